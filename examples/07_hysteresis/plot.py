"""<delta> against U on both branches of a shear.ramp run: plot.py RUN.h5 [OUT.png]."""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

run = h5py.File(sys.argv[1], "r")
ramp = run["ramp"]
U, direction = ramp["U"][()], ramp["direction"][()]
mean, error = ramp["mean_delta"][()], ramp["mean_delta_error"][()]
up, down = direction >= 0, direction < 0
fig, ax = plt.subplots(figsize=(5, 3.8))
ax.errorbar(U[up], mean[up], error[up], fmt="o-", label="U going up", capsize=2)
ax.errorbar(U[down], mean[down], error[down], fmt="s--", label="U going down", capsize=2)
ax.set_xlabel(r"$U$ [$\sigma_1/\tau$]")
ax.set_ylabel(r"$\langle\delta\rangle$ [$\sigma_1$] (second half of each plateau)")
ax.legend()
fig.tight_layout()
out = sys.argv[2] if len(sys.argv) > 2 else sys.argv[1].replace(".h5", "_ramp.png")
fig.savefig(out, dpi=120)
print(out)
