#!/usr/bin/python3
"""Phase diagram of the reduced model: delta+ over (log U, log gamma), with U_c(gamma) and
the regions where the local gamma-exponent is near -1/2 and near -2/3 outlined.

With /measured in the file (`dilatancy-model phase --table TABLE.h5`), the runs' <delta> are
drawn on the same colour scale (open circles: below one grain diameter).

usage: phase_diagram.py PHASE.h5 OUT.png     (PHASE.h5 from `dilatancy-model phase`)
"""
import sys

import h5py
import numpy as np
from matplotlib.colors import LogNorm

from _common import MODEL_KEYS, parameter_caption, plt, save, usage

TOLERANCE = 0.05  # |exponent - target| below this counts as "near"


def main(argv):
    src, out = usage(argv, "phase diagram")
    with h5py.File(src, "r") as h5:
        U = h5["grid/U"][()]
        gamma = h5["grid/gamma"][()]
        delta = h5["phase/delta_plus"][()]
        slope = h5["phase/dlndelta_dlngamma"][()]
        defined = h5["phase/exponents_defined"][()].astype(bool)
        U_c = h5["per_gamma/U_c"][()]
        caption = parameter_caption(h5, MODEL_KEYS)
        measured = None
        if "measured" in h5:  # `phase --table`: simulated runs drawn on the model
            m = h5["measured"]
            measured = (m["U"][()], m["gamma"][()], m["mean_delta"][()])

    fig, ax = plt.subplots(figsize=(7.5, 6))
    shown = np.ma.masked_where(delta <= 0, delta)
    mesh = ax.pcolormesh(U, gamma, shown, shading="nearest", cmap="viridis",
                         norm=LogNorm(vmin=max(shown.min(), 1e-3 * shown.max()), vmax=shown.max()))
    ax.set_facecolor("0.85")  # no dilation (U < U_c)
    fig.colorbar(mesh, ax=ax, label=r"$\delta_+$  [$\sigma_1$]   (grey: no dilation)")
    inside = (U_c >= U[0]) & (U_c <= U[-1])
    ax.plot(U_c[inside], gamma[inside], "w-", lw=2.0, label=r"$U_c(\gamma)$")
    for target, colour, label in [(-0.5, "tab:red", r"$\partial\ln\delta_+/\partial\ln\gamma \approx -1/2$"),
                                  (-2.0 / 3.0, "tab:orange", r"$\partial\ln\delta_+/\partial\ln\gamma \approx -2/3$")]:
        near = (defined & (np.abs(slope - target) < TOLERANCE)).astype(float)
        if near.any():
            ax.contour(U, gamma, near, levels=[0.5], colors=colour, linewidths=1.6)
            ax.plot([], [], color=colour, lw=1.6, label=label + f" (±{TOLERANCE})")
    if measured is not None and measured[0].size:
        mU, mg, md = measured
        dilated = md >= 1.0  # one grain diameter, the U_c convention of SPEC §3
        if dilated.any():
            ax.scatter(mU[dilated], mg[dilated], c=md[dilated], cmap="viridis", norm=mesh.norm,
                       s=46, edgecolors="k", linewidths=0.9, zorder=3,
                       label=r"runs: $\langle\delta\rangle \geq \sigma_1$ (same colour scale: agreement blends in)")
        if (~dilated).any():
            ax.scatter(mU[~dilated], mg[~dilated], facecolors="none", edgecolors="k", s=40,
                       linewidths=1.0, zorder=3, label=r"runs: $\langle\delta\rangle < \sigma_1$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"shear velocity $U$  [$\sigma_1/\sqrt{\sigma_1/g}$]")
    ax.set_ylabel(r"damping $\gamma$")
    ax.set_title("reduced model: dilation $\\delta_+(U,\\gamma)$", fontsize=11)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.8)
    fig.text(0.01, 0.005, caption, fontsize=6.5)
    save(fig, out)


if __name__ == "__main__":
    main(sys.argv)
