#!/usr/bin/python3
"""The reduction of one run, in four panels: delta(t) with the transient cut and <delta> +- error;
the Welch spectrum S(f) with <f> (and its values at f_max/2, f_max/4) and the peak marked;
v_x(y)/U and the granular temperature; the area fraction phi(y) with the dilated layer shaded.

usage: reduction.py RUN.h5 OUT.png    (RUN.h5 after `dilatancy-fit reduce`, which calls this
with --plot). Reads datasets by name and ignores anything else in the file.
"""
import os
import sys
import textwrap

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def attr(group, key, default=float("nan")):
    return float(group.attrs[key]) if key in group.attrs else default


def text(group, key):
    v = group.attrs.get(key, b"")
    return v.decode() if isinstance(v, bytes) else str(v)


def save(fig, out_png):
    """Write OUT.png.partial, then rename: a PNG under its final name is always complete."""
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


def main(argv):
    if len(argv) != 3:
        sys.exit(f"usage: {os.path.basename(argv[0])} RUN.h5 OUT.png   (after dilatancy-fit reduce)")
    src, out = argv[1], argv[2]
    with h5py.File(src, "r") as h5:
        if "reduction" not in h5:
            sys.exit(f"{src}: no /reduction (run dilatancy-fit reduce first)")
        red = h5["reduction"]
        t = h5["observables/delta/time"][()]
        delta = h5["observables/delta/value"][()]
        f = red["spectrum/frequency"][()]
        S = red["spectrum/density"][()]
        r = {k: attr(red, k) for k in red.attrs if not isinstance(red.attrs[k], bytes)}
        method = text(red, "transient_method")
        threshold = attr(red, "layer_threshold")
        warnings = [w for w in text(red, "warnings").split("\n") if w]
        prof = h5.get("observables/profiles")
        profiles = None
        if prof is not None and all(k in prof for k in ("vx", "area_fraction", "granular_temperature")):
            profiles = {k: prof[k]["value"][()] for k in ("vx", "area_fraction", "granular_temperature")}
            profiles["y"] = prof["vx/y"][()]

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    T0, mean, err = r["transient_end"], r["mean_delta"], r["mean_delta_error"]
    ax.plot(t, delta, "C0-", lw=0.7, label=r"$\delta(t)$")
    ax.axvspan(t[0], T0, color="0.9", zorder=0, label=f"transient ({method}): t < {T0:.4g}")
    ax.axhline(mean, color="C3", lw=1.2, label=rf"$\langle\delta\rangle$ = {mean:.4g} $\pm$ {err:.2g}")
    ax.axhspan(mean - err, mean + err, color="C3", alpha=0.25, lw=0)
    ax.set_xlabel(r"time [$\sqrt{\sigma_1/g}$]")
    ax.set_ylabel(r"$\delta = L_y(t) - L_y(0)$  [$\sigma_1$]")
    ax.set_title(rf"dilation; $N_{{eff}}$ = {r['n_effective']:.3g}, $\tau_{{int}}$ = {r['tau_int']:.3g}",
                 fontsize=10)
    ax.legend(fontsize=8)

    ax = axes[0, 1]
    keep = f > 0
    ax.loglog(f[keep], S[keep], "C0-", lw=1, label="Welch PSD (Hann)")
    ax.axvline(r["f_mean"], color="C3", lw=1.5, label=rf"$\langle f\rangle$ = {r['f_mean']:.4g} ($f_{{max}}$ = {r['f_max']:.3g})")
    ax.axvline(r["f_mean_at_half_fmax"], color="C3", ls="--", lw=0.8,
               label=rf"$\langle f\rangle$ at $f_{{max}}/2$ = {r['f_mean_at_half_fmax']:.4g}")
    ax.axvline(r["f_mean_at_quarter_fmax"], color="C3", ls=":", lw=0.8,
               label=rf"$\langle f\rangle$ at $f_{{max}}/4$ = {r['f_mean_at_quarter_fmax']:.4g}")
    if np.isfinite(r["f_peak"]):
        ax.axvline(r["f_peak"], color="k", ls="-.", lw=0.8, label=f"peak {r['f_peak']:.4g}")
    ax.set_xlabel(r"frequency $f$ [$\sqrt{g/\sigma_1}$]")
    ax.set_ylabel(r"$S(f)$  [$\sigma_1^2\,\sqrt{\sigma_1/g}$]")
    ax.set_title(rf"spectrum of $\delta - \langle\delta\rangle$;  F = {r['F']:.4g}, x = {r['x']:.4g}",
                 fontsize=10)
    ax.legend(fontsize=7)

    ax_v, ax_phi = axes[1, 0], axes[1, 1]
    if profiles is not None:
        y = profiles["y"]
        top = r["dilated_layer_top"]
        inside = y <= top + 2.0 if np.isfinite(top) else np.ones_like(y, dtype=bool)
        U = r["U"]
        ax_v.plot(profiles["vx"][inside] / U, y[inside], "C0.-", label=r"$v_x/U$")
        temp = profiles["granular_temperature"][inside]
        if temp.max() > 0:
            ax_v.plot(temp / temp.max(), y[inside], "C2.-", lw=0.8,
                      label=f"T / max T  (max {temp.max():.3g} m g σ1)")
        ax_phi.plot(profiles["area_fraction"][inside], y[inside], "C1.-", label=r"$\phi(y)$")
        for ax in (ax_v, ax_phi):
            bottom = r["dilated_layer_bottom"]
            if np.isfinite(bottom):
                ax.axhspan(bottom, top, color="C3", alpha=0.12,
                           label=f"dilated layer, h = {r['dilated_layer_thickness']:.3g}")
            if np.isfinite(top):
                ax.axhline(top, color="k", lw=0.8, label=f"piston line Y = {top:.4g}")
            ax.set_ylabel(r"$y$ [$\sigma_1$]")
        if np.isfinite(r["dilated_layer_phi"]):
            ax_phi.axvline(r["dilated_layer_phi"], color="C3", ls="--", lw=1,
                           label=rf"layer $\phi$ = {r['dilated_layer_phi']:.3f}")
        if np.isfinite(r["bulk_phi"]):
            ax_phi.axvline(r["bulk_phi"], color="0.4", ls=":", lw=1, label=rf"bulk $\phi$ = {r['bulk_phi']:.3f}")
        ax_v.set_xlabel(r"$v_x/U$,  $T/T_{max}$")
        ax_phi.set_xlabel(r"area fraction $\phi$")
        ax_v.set_title(f"profiles (threshold {threshold:.3g} U)", fontsize=10)
        ax_v.legend(fontsize=7)
        ax_phi.legend(fontsize=7)
    else:
        for ax in (ax_v, ax_phi):
            ax.text(0.5, 0.5, "no profiles in this run", ha="center", transform=ax.transAxes)
    lines = [os.path.basename(src)] + [f"warning: {w}" for w in warnings]
    caption = "\n".join(textwrap.fill(line, 190) for line in lines)
    fig.tight_layout(rect=(0, 0.02 * (1 + caption.count("\n")), 1, 1))
    fig.text(0.01, 0.003, caption, fontsize=6, va="bottom")
    save(fig, out)


if __name__ == "__main__":
    main(sys.argv)
