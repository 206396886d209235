#!/usr/bin/python3
"""U-scan of the reduced model at one gamma: delta+ and delta- against U, the fold at U_c.

usage: scan.py SCAN.h5 OUT.png     (SCAN.h5 from `dilatancy-model scan --out`)
"""
import sys

import h5py
import numpy as np

from _common import MODEL_KEYS, parameter_caption, plt, save, usage


def main(argv):
    src, out = usage(argv, "U-scan")
    with h5py.File(src, "r") as h5:
        s = h5["scan"]
        U = s["U"][()]
        plus, minus = s["delta_plus"][()], s["delta_minus"][()]
        dilated = s["dilated"][()].astype(bool)
        asymptote = s["asymptote"][()]
        gamma, U_c, delta_c = (float(s.attrs[k]) for k in ("gamma", "U_c", "delta_c"))
        caption = parameter_caption(h5, MODEL_KEYS)

    fig, ax = plt.subplots(figsize=(7, 5))
    # Both branches start at the fold (U_c, delta_c), which is rarely a grid point.
    branch_U = np.concatenate([[U_c], U[dilated]])
    ax.plot(branch_U, np.concatenate([[delta_c], plus[dilated]]), "C0-", lw=2,
            label=r"$\delta_+$ (stable)")
    ax.plot(branch_U, np.concatenate([[delta_c], minus[dilated]]), "C3--", lw=2,
            label=r"$\delta_-$ (unstable threshold)")
    ax.plot(U, asymptote, "k:", lw=1, label=r"$\sqrt{b}\,U^{3/2}$")
    ax.plot([U_c], [delta_c], "ko", ms=6, label=rf"fold: $U_c$={U_c:.4g}, $\delta_c$={delta_c:.4g}")
    if U[0] < U_c:
        ax.axvspan(U[0], min(U_c, U[-1]), color="0.9", zorder=0,
                   label=r"$U < U_c$: $\delta_+ = 0$, compact (no dilation)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("shear velocity $U$")
    ax.set_ylabel(r"dilation $\delta$  [$\sigma_1$]")
    ax.set_title(rf"reduced model at $\gamma$ = {gamma:.4g}", fontsize=11)
    ax.legend(fontsize=8)
    fig.text(0.01, 0.005, caption, fontsize=6.5)
    save(fig, out)


if __name__ == "__main__":
    main(sys.argv)
