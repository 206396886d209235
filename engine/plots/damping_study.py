#!/usr/bin/python3
"""Work-precision plot of `dilatancy-sim damping-study`: the short-horizon RMS position error
against wall time (top) and against force evaluations (bottom), one column per studied gamma',
sub-stepped half-step Verlet against the ARKODE IMEX settings.

usage: damping_study.py DAMPING_STUDY.h5 OUT.png
"""
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = {"half_step_verlet": "o", "ark324": "s", "ark436": "D", "ars222": "^"}


def text(values):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def main(argv):
    if len(argv) != 3:
        sys.exit(f"usage: {os.path.basename(argv[0])} DAMPING_STUDY.h5 OUT.png")
    path, out_png = argv[1], argv[2]
    with h5py.File(path, "r") as h5:
        scenes = sorted(k for k in h5.keys() if k.startswith("scene_"))
        fig, axes = plt.subplots(2, len(scenes), figsize=(5.5 * len(scenes), 8), squeeze=False)
        for column, name in enumerate(scenes):
            g = h5[name]
            labels = text(g["label"][()])
            families = text(g["family"][()])
            error = g["error_rms"][()]
            seconds = g["cpu_seconds"][()]
            passes = g["force_passes"][()]
            methods = [label.split(" ")[0] for label in labels]
            for row, cost in enumerate((seconds, passes)):
                ax = axes[row][column]
                for method in sorted(set(methods)):
                    pick = [i for i, m in enumerate(methods) if m == method]
                    xs = [cost[i] for i in pick]
                    ys = [error[i] for i in pick]
                    key = "half_step_verlet" if families[pick[0]] == "substep" else method
                    shown = "HS sub-stepped (n)" if families[pick[0]] == "substep" else f"IMEX {method}"
                    order = sorted(range(len(xs)), key=lambda i: xs[i])
                    ax.loglog([xs[i] for i in order], [ys[i] for i in order], marker=MARKERS.get(key, "x"),
                              linestyle="-" if families[pick[0]] == "substep" else ":", label=shown)
                    if families[pick[0]] == "substep":
                        for i in pick:
                            ax.annotate(labels[i].split("=")[-1], (cost[i], error[i]), fontsize=7,
                                        textcoords="offset points", xytext=(3, 3))
                ref = float(g.attrs["reference_self_error"])
                ax.axhline(ref, color="grey", linewidth=0.8, linestyle="--", label="reference's own error")
                ax.set_xlabel("CPU time [s], one core" if row == 0 else "force evaluations (contact-list passes)")
                ax.set_ylabel("RMS position error at T [sigma1]")
                ax.set_title(f"gamma' = {float(g.attrs['gamma']):g}, zeta_gg = {float(g.attrs['zeta_grain_grain']):.3g}")
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=7)
        fig.subplots_adjust(hspace=0.3)
        fig.suptitle(f"damping-study: N = {int(h5.attrs['N'])}, dt = {float(h5.attrs['dt']):g}, "
                     f"T = {float(h5.attrs['horizon']):g}")
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


if __name__ == "__main__":
    main(sys.argv)
