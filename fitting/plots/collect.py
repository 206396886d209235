#!/usr/bin/python3
"""The collected table of a sweep in two pictures.

delta_vs_U.png:     <delta> against U with error bars, one curve per (law, gamma'); the U_c
                    threshold as a dashed line and each U_c with its error bar on it (filled:
                    bracketed by data, open: extrapolated).
delta_vs_gamma.png: left, <delta> against gamma' with error bars, one curve per (law, U);
                    right, U_c(gamma') with error bars (open markers: extrapolated).

usage: collect.py TABLE.h5 DELTA_VS_U.png DELTA_VS_GAMMA.png   (TABLE.h5 from
`dilatancy-fit collect`, which calls this with --plot). Reads datasets by name.
"""
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def strings(dataset):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in dataset[()]]


def save(fig, out_png):
    """Write OUT.png.partial, then rename: a PNG under its final name is always complete."""
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


def log_if_wide(ax, axis, values):
    v = np.asarray([x for x in values if np.isfinite(x)])
    if v.size and v.min() > 0 and v.max() / v.min() > 4:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")


def main(argv):
    if len(argv) != 4:
        sys.exit(f"usage: {os.path.basename(argv[0])} TABLE.h5 DELTA_VS_U.png DELTA_VS_GAMMA.png")
    src, out_u, out_gamma = argv[1:4]
    with h5py.File(src, "r") as h5:
        pts = h5["points"]
        law = strings(pts["law"])
        U, gamma = pts["U"][()], pts["gamma"][()]
        delta, err = pts["mean_delta"][()], pts["mean_delta_error"][()]
        uc = h5["uc"]
        uc_law = strings(uc["law"])
        uc_gamma, uc_U, uc_err = uc["gamma"][()], uc["U_c"][()], uc["U_c_error"][()]
        uc_bracketed, uc_estimated = uc["bracketed"][()], uc["estimated"][()]
        uc_threshold = uc["threshold"][()]
        sweep = h5.attrs.get("sweep_dir", b"")
        sweep = sweep.decode() if isinstance(sweep, bytes) else str(sweep)

    groups = sorted(set(zip(law, gamma)))
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(groups), 1)))

    # --- <delta> against U ----------------------------------------------------------------
    fig, ax = plt.subplots(figsize=(7, 5))
    for colour, (lw, g) in zip(colours, groups):
        sel = [i for i in range(len(U)) if law[i] == lw and gamma[i] == g]
        order = sorted(sel, key=lambda i: U[i])
        ax.errorbar(U[order], delta[order], yerr=err[order], fmt="o-", ms=4, capsize=3,
                    color=colour, label=f"{lw}, $\\gamma'$ = {g:g}")
        for j in range(len(uc_U)):
            if uc_law[j] == lw and uc_gamma[j] == g and uc_estimated[j]:
                ax.errorbar([uc_U[j]], [uc_threshold[j]], xerr=[uc_err[j]], fmt="D", ms=7,
                            capsize=4, color=colour,
                            mfc=colour if uc_bracketed[j] else "none")
    for t in sorted(set(uc_threshold)):
        ax.axhline(t, ls="--", color="grey", lw=1)
    log_if_wide(ax, "x", U)
    ax.set_xlabel("U  [$\\sigma_1/\\tau$]")
    ax.set_ylabel("$\\langle\\delta\\rangle$  [$\\sigma_1$]")
    ax.set_title("$\\langle\\delta\\rangle(U)$; dashed: $U_c$ threshold, ◆ $U_c$ (open: extrapolated)",
                 fontsize=9)
    ax.legend(fontsize=8)
    fig.text(0.01, -0.02, sweep, fontsize=7, color="grey")
    save(fig, out_u)

    # --- <delta> against gamma', and U_c(gamma') --------------------------------------------
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
    curves = sorted(set(zip(law, U)))
    colours = plt.cm.plasma(np.linspace(0, 0.9, max(len(curves), 1)))
    for colour, (lw, u) in zip(colours, curves):
        sel = sorted([i for i in range(len(U)) if law[i] == lw and U[i] == u], key=lambda i: gamma[i])
        left.errorbar(gamma[sel], delta[sel], yerr=err[sel], fmt="o-", ms=4, capsize=3,
                      color=colour, label=f"{lw}, U = {u:g}")
    log_if_wide(left, "x", gamma)
    left.set_xlabel("$\\gamma'$  [$1/\\tau$]")
    left.set_ylabel("$\\langle\\delta\\rangle$  [$\\sigma_1$]")
    left.set_title("$\\langle\\delta\\rangle(\\gamma')$ at fixed U", fontsize=9)
    left.legend(fontsize=7, ncol=2)
    for lw in sorted(set(uc_law)):
        sel = sorted([j for j in range(len(uc_U)) if uc_law[j] == lw and uc_estimated[j]],
                     key=lambda j: uc_gamma[j])
        if not sel:
            continue
        line = right.errorbar(uc_gamma[sel], uc_U[sel], yerr=uc_err[sel], fmt="-", capsize=3,
                              label=lw)
        colour = line.lines[0].get_color()
        for j in sel:
            right.plot([uc_gamma[j]], [uc_U[j]], "o", ms=6, color=colour,
                       mfc=colour if uc_bracketed[j] else "none")
    log_if_wide(right, "x", uc_gamma)
    right.set_xlabel("$\\gamma'$  [$1/\\tau$]")
    right.set_ylabel("$U_c$  [$\\sigma_1/\\tau$]")
    right.set_title("$U_c(\\gamma')$: $\\langle\\delta\\rangle(U)$ = threshold (open: extrapolated)",
                    fontsize=9)
    if right.lines:
        right.legend(fontsize=8)
    else:
        right.text(0.5, 0.5, "no U_c estimate", ha="center", va="center", transform=right.transAxes)
    save(fig, out_gamma)


if __name__ == "__main__":
    main(sys.argv)
