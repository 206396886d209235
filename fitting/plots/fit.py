#!/usr/bin/python3
"""The fits of `dilatancy-fit fit` in four pictures, drawn from FIT.h5 alone (the data points,
the fitted curves and the paper's are all in it; no model is evaluated here).

F.png:        <f>/gamma against x = sqrt(g/sigma)/gamma, the runs coloured by U (the collapse
              over U), every fitted F(x) model and the paper's Eq. 14 (dashed).
collapse.png: <delta>/U^(3/2) against gamma for the runs in the C1, C2 fit, coloured by U, with
              lines of slope -1/2 and -2/3 (paper Eq. 17, 18) and the fit's large-U limit
              sqrt(b(gamma)).
Uc.png:       U_c / F^(3/5) against gamma (paper Fig. 7): the table's U_c (filled: bracketed by
              runs, open: extrapolated), the fit's K sigma gamma and the paper's
              (27 phi^2/4)^(1/5) sigma gamma.
delta.png:    <delta> against U, one colour per gamma, with the fitted model's delta+ (0 below
              U_c, the jump at U_c drawn) and the threshold of the fit.

usage: fit.py FIT.h5 F.png COLLAPSE.png UC.png DELTA.png
"""
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def save(fig, out_png):
    """Write OUT.png.partial, then rename: a PNG under its final name is always complete."""
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


def colour_norm(values):
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return LogNorm(1, 10)
    lo, hi = v.min(), v.max()
    return LogNorm(lo, hi if hi > lo else lo * 1.01)


def add_caption(fig, h5):
    """The provenance line under the axes, clear of the x label."""
    fig.subplots_adjust(bottom=0.17)
    fig.text(0.01, 0.01, caption(h5), fontsize=6.5)


def caption(h5):
    a = h5.attrs
    return (f"{text(a.get('table', ''))}  law {text(a.get('law', ''))}  bootstrap {a.get('bootstrap', '')} "
            f"(seed {a.get('seed', '')})  F for C1, C2: {text(a.get('F_model', ''))}")


def fitted_models(h5):
    out = []
    for name in h5["fits"]:
        g = h5["fits"][name]
        if name != "dilation" and g.attrs.get("fitted", 0) == 1:
            out.append((name, g))
    return out


def draw_F(h5, out):
    d = h5["data"]
    used = d["used_for_F"][()].astype(bool)
    x, F, err, U = d["x"][()][used], d["F"][()][used], d["F_error"][()][used], d["U"][()][used]
    fig, ax = plt.subplots(figsize=(7, 5))
    norm = colour_norm(U)
    ax.errorbar(x, F, yerr=err, fmt="none", ecolor="0.6", elinewidth=0.8, zorder=1)
    sc = ax.scatter(x, F, c=U, cmap="viridis", norm=norm, s=22, edgecolors="k", linewidths=0.3, zorder=2)
    fig.colorbar(sc, ax=ax, label=r"$U$")
    curves = h5["curves/F"]
    xs = curves["x"][()]
    for name, g in fitted_models(h5):
        if name not in curves:
            continue
        y = curves[name][()]
        y = np.where(y > 0, y, np.nan)
        used_mark = " [C1, C2]" if name == text(h5.attrs.get("F_model", "")) else ""
        ax.plot(xs, y, lw=1.4, label=f"{name}: AIC {g.attrs['aic']:.4g}{used_mark}")
    paper = np.where(curves["paper"][()] > 0, curves["paper"][()], np.nan)
    ax.plot(xs, paper, "k--", lw=1.2, label=r"paper: $0.035 + 2.781x^{2/3} - 1.942x^{5/9}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$x = \sqrt{g/\sigma}/\gamma$")
    ax.set_ylabel(r"$F = \langle f\rangle/\gamma$")
    ax.set_title(r"scaling function $F(x)$: collapse over $U$ and the fits", fontsize=11)
    ax.legend(fontsize=7, loc="best")
    add_caption(fig, h5)
    save(fig, out)


def draw_collapse(h5, out):
    d = h5["data"]
    used = d["used_for_delta"][()].astype(bool)
    fig, ax = plt.subplots(figsize=(7, 5))
    if used.any():
        U, gamma, delta = d["U"][()][used], d["gamma"][()][used], d["mean_delta"][()][used]
        err = d["delta_error"][()][used]
        y = delta / U ** 1.5
        ax.errorbar(gamma, y, yerr=err / U ** 1.5, fmt="none", ecolor="0.6", elinewidth=0.8, zorder=1)
        sc = ax.scatter(gamma, y, c=U, cmap="viridis", norm=colour_norm(U), s=24, edgecolors="k",
                        linewidths=0.3, zorder=2)
        fig.colorbar(sc, ax=ax, label=r"$U$")
        g0, y0 = np.exp(np.mean(np.log(gamma))), np.exp(np.mean(np.log(y)))
        gs = np.geomspace(gamma.min() / 1.5, gamma.max() * 1.5, 50)
        ax.plot(gs, y0 * (gs / g0) ** -0.5, "r-", lw=1.0, label="slope -1/2 (small gamma)")
        ax.plot(gs, y0 * (gs / g0) ** (-2.0 / 3.0), color="tab:orange", lw=1.0,
                label="slope -2/3 (larger gamma)")
        if "curves/collapse" in h5:
            c = h5["curves/collapse"]
            ok = c["defined"][()].astype(bool)
            ax.plot(c["gamma"][()][ok], c["sqrt_b"][()][ok], "k--", lw=1.2,
                    label=r"fit: large-$U$ limit $\sqrt{b(\gamma)}$")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no run above the threshold", ha="center", transform=ax.transAxes)
    ax.set_xlabel(r"damping $\gamma$")
    ax.set_ylabel(r"$\langle\delta\rangle / U^{3/2}$")
    ax.set_title(r"$\langle\delta\rangle/U^{3/2}$ against $\gamma$ (paper Fig. 6)", fontsize=11)
    add_caption(fig, h5)
    save(fig, out)


def draw_uc(h5, out):
    uc = h5["uc"]
    fig, ax = plt.subplots(figsize=(7, 5))
    gamma = uc["gamma"][()]
    if gamma.size:
        ratio, err = uc["Uc_over_F35"][()], uc["Uc_over_F35_error"][()]
        bracketed = uc["bracketed"][()].astype(bool)
        for mask, face, label in [(bracketed, None, "U_c (bracketed by runs)"),
                                  (~bracketed, "none", "U_c (extrapolated)")]:
            if mask.any():
                ax.errorbar(gamma[mask], ratio[mask], yerr=err[mask], fmt="o", color="tab:blue",
                            mfc=face, ms=5, capsize=2, label=label)
    if "curves/uc" in h5:
        c = h5["curves/uc"]
        ax.plot(c["gamma"][()], c["model"][()], "k-", lw=1.3, label=r"fit: $K\sigma\gamma$")
        ax.plot(c["gamma"][()], c["paper"][()], "k--", lw=1.0,
                label=r"paper: $(27\phi^2/4)^{1/5}\sigma\gamma$ ($C_1 = C_2 = 1$)")
    if not gamma.size:
        ax.text(0.5, 0.5, "no U_c estimate in the table", ha="center", transform=ax.transAxes)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"damping $\gamma$")
    ax.set_ylabel(r"$U_c / F^{3/5}$")
    ax.set_title(r"$U_c/F^{3/5}$ against $\gamma$ (paper Fig. 7)", fontsize=11)
    ax.legend(fontsize=7)
    add_caption(fig, h5)
    save(fig, out)


def draw_delta(h5, out):
    d = h5["data"]
    U, gamma, delta, err = d["U"][()], d["gamma"][()], d["mean_delta"][()], d["delta_error"][()]
    finite = np.isfinite(delta)
    gammas = np.unique(gamma[finite])
    colours = plt.cm.plasma(np.linspace(0.0, 0.85, max(len(gammas), 1)))
    fig, ax = plt.subplots(figsize=(7, 5))
    curves = h5["curves/delta"] if "curves/delta" in h5 else None
    for colour, g in zip(colours, gammas):
        m = finite & (gamma == g)
        ax.errorbar(U[m], delta[m], yerr=err[m], fmt="o", color=colour, ms=4, capsize=2,
                    label=rf"$\gamma$ = {g:.3g}")
        if curves is None:
            continue
        row = np.nonzero(np.isclose(curves["gamma"][()], g, rtol=1e-12, atol=0))[0]
        if row.size == 0 or not curves["defined"][row[0]]:
            continue
        Us, dp = curves["U"][()], curves["delta_plus"][row[0]]
        ax.plot(Us, dp, "-", color=colour, lw=1.1)
        Uc = curves["U_c"][row[0]]
        if Us[0] <= Uc <= Us[-1]:
            ax.plot([Uc, Uc], [0.0, curves["delta_c"][row[0]]], ":", color=colour, lw=1.0)
    threshold = h5["options"].attrs.get("delta_threshold", None)
    if threshold is not None:
        ax.axhline(float(threshold), color="0.4", ls="--", lw=0.8, label="threshold of the fit")
    ax.set_xscale("log")
    ax.set_xlabel(r"shear velocity $U$")
    ax.set_ylabel(r"$\langle\delta\rangle$  [$\sigma_1$]")
    ax.set_title(r"$\langle\delta\rangle(U)$ and the fitted $\delta_+$ (0 below $U_c$)", fontsize=11)
    ax.legend(fontsize=6.5, ncol=2)
    add_caption(fig, h5)
    save(fig, out)


def main(argv):
    if len(argv) != 6:
        sys.exit("usage: fit.py FIT.h5 F.png COLLAPSE.png UC.png DELTA.png")
    with h5py.File(argv[1], "r") as h5:
        draw_F(h5, argv[2])
        draw_collapse(h5, argv[3])
        draw_uc(h5, argv[4])
        draw_delta(h5, argv[5])


if __name__ == "__main__":
    main(sys.argv)
