#!/usr/bin/python3
"""The work-precision report of `dilatancy-sim precision`, six log-log panels:
tier 1 restitution error against force evaluations per collision (gamma' = the scene's, solid;
gamma' = 0, dashed); tier 2 position error against wall time (damped, elastic); tier 2 piston Y
error against wall time (explicit piston vs SUNDIALS at several tolerances); tier 3 relative
energy residual against wall time; the error bar of <delta> against the averaging window.
One colour and marker per stepper family.

usage: precision.py precision.h5 OUT.png   (the tool calls it; it can be rerun by hand).
Reads datasets by name and ignores anything else in the file.
"""
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {
    "half_step_verlet": ("C0", "o"),
    "velocity_verlet": ("C1", "s"),
    "runge_kutta4": ("C2", "^"),
    "dopri5": ("C3", "D"),
    "mclachlan": ("C4", "v"),
    "sundials": ("C5", "P"),
}


def text(values):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def save(fig, out_png):
    """Write OUT.png.partial, then rename: a PNG under its final name is always complete."""
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


def line(ax, x, y, key, label, dashed=False):
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = (x > 0) & (y > 0)
    if not keep.any():
        return
    order = np.argsort(x[keep])
    colour, marker = STYLE[key]
    ax.loglog(x[keep][order], y[keep][order], ls="--" if dashed else "-", color=colour, marker=marker,
              ms=5, lw=1.2, mfc="none" if dashed else colour, label=label)


def main(argv):
    if len(argv) != 3:
        sys.exit(f"usage: {os.path.basename(argv[0])} precision.h5 OUT.png")
    src, out = argv[1], argv[2]
    with h5py.File(src, "r") as h5:
        gamma = float(h5.attrs["gamma"])
        dt0 = float(h5.attrs["scene_dt"])
        r1 = {k: h5["restitution"][k][()] for k in h5["restitution"]}
        r1["stepper"] = text(r1["stepper"])
        t2 = {k: h5["trajectory"][k][()] for k in h5["trajectory"] if isinstance(h5["trajectory"][k], h5py.Dataset)}
        for k in ("group", "stepper", "piston"):
            t2[k] = text(t2[k])
        horizon = float(h5["trajectory"].attrs["horizon"])
        lr = {k: h5["long_runs"][k][()] for k in h5["long_runs"]}
        for k in ("stepper", "piston"):
            lr[k] = text(lr[k])
        common_time = float(h5["long_runs"].attrs.get("common_time", 0.0))
        st = h5["statistics"]
        stats = {k: st[k][()] for k in st}
        stats_attrs = {k: st.attrs[k] for k in st.attrs}
        title = f"{text([h5.attrs['scene']])[0]}: N = {int(h5.attrs['grains'])}, gamma' = {gamma:g}, " \
                f"dt = {float(h5.attrs['scene_dt']):g}; dilatancy {text([h5.attrs['dilatancy_version']])[0]} " \
                f"({text([h5.attrs['git_hash']])[0]})"

    fig, axes = plt.subplots(2, 3, figsize=(16, 9.5))
    families = list(STYLE)[:-1]

    ax = axes[0, 0]
    for fam in families:
        for g, dashed in ((gamma, False), (0.0, True)):
            sel = [i for i, s in enumerate(r1["stepper"]) if s == fam and r1["gamma"][i] == g and r1["applicable"][i]]
            if sel:
                line(ax, r1["force_evaluations"][sel], r1["error_max"][sel], fam, f"{fam}, gamma'={g:g}", dashed)
    ax.set_xlabel("force evaluations per collision")
    ax.set_ylabel("max |e - e_exact| over contact phases")
    ax.set_title("tier 1: two-disk restitution", fontsize=10)
    ax.legend(fontsize=6.5, ncol=2)

    def tier2(ax, group, key, ylabel):
        for fam in families:
            sel = [i for i in range(len(t2["group"])) if t2["group"][i] == group and t2["stepper"][i] == fam
                   and t2["piston"][i] == "explicit" and not t2["is_reference"][i]]
            if sel:
                line(ax, t2["wall_seconds"][sel], t2[key][sel], fam, fam)
        sel = [i for i in range(len(t2["group"])) if t2["group"][i] == group and t2["piston"][i] == "sundials"
               and t2["tolerance"][i] == 1e-8]
        if sel:
            line(ax, t2["wall_seconds"][sel], t2[key][sel], "sundials", "half-step + SUNDIALS piston (rtol 1e-8), dt sweep")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)

    tier2(axes[0, 1], "damped", "position_error", "max over grains |r - r_ref| [sigma1]")
    axes[0, 1].set_title(f"tier 2: trajectory over T2 = {horizon:g}, gamma' = {gamma:g}", fontsize=10)
    tier2(axes[0, 2], "elastic", "position_error", "max over grains |r - r_ref| [sigma1]")
    axes[0, 2].set_title(f"tier 2: trajectory over T2 = {horizon:g}, gamma' = 0", fontsize=10)

    ax = axes[1, 0]
    tier2(ax, "damped", "piston_error", "|Y - Y_ref| [sigma1]")
    # The CVODE tolerance sweep at the scene's dt, labelled by rtol.
    sel = [i for i in range(len(t2["group"])) if t2["group"][i] == "damped" and t2["piston"][i] == "sundials"]
    tol_sel = [i for i in sel if t2["dt"][i] == dt0]
    for i in tol_sel:
        ax.annotate(f"rtol {t2['tolerance'][i]:g}", (t2["wall_seconds"][i], max(t2["piston_error"][i], 1e-300)),
                    fontsize=6, color=STYLE["sundials"][0])
    ax.set_title("tier 2: piston Y error (explicit vs SUNDIALS)", fontsize=10)

    ax = axes[1, 1]
    for fam, piston, key in (("half_step_verlet", "explicit", "half_step_verlet"),
                             ("velocity_verlet", "explicit", "velocity_verlet"),
                             ("half_step_verlet", "sundials", "sundials")):
        sel = [i for i in range(len(lr["stepper"])) if lr["stepper"][i] == fam and lr["piston"][i] == piston]
        if sel:
            # Runs of different lengths: the wall time they took for the common time.
            wall = lr["wall_seconds"][sel] * common_time / lr["duration"][sel]
            line(ax, wall, np.abs(lr["relative_residual"][sel]), key,
                 f"{fam}" + (" + SUNDIALS piston" if piston == "sundials" else ""))
            for i, w in zip(sel, wall):
                ax.annotate(f"dt {lr['dt'][i]:g}", (w, max(abs(lr["relative_residual"][i]), 1e-300)),
                            fontsize=6, color=STYLE[key][0])
    ax.set_xlabel(f"wall time for {common_time:g} time units [s]")
    ax.set_ylabel("|energy residual| / dissipated")
    ax.set_title(f"tier 3: long sheared runs (residual at t = {common_time:g})", fontsize=10)
    ax.legend(fontsize=7)

    ax = axes[1, 2]
    if int(stats_attrs.get("available", 0)) and len(stats.get("window_length", [])):
        w = stats["window_length"]
        ax.loglog(w, stats["block_error"], "C0o-", label="block-averaging error (mean over windows)")
        many = stats["windows"] >= 3
        if many.any():
            ax.loglog(w[many], stats["scatter_of_means"][many], "C1s", label="scatter of window means")
        ax.loglog(w, stats["predicted_error"], "k--", lw=1, label=r"full-series error $\times\sqrt{L/T}$")
        mean = float(stats_attrs["mean_delta"])
        for target, colour in zip(stats["target_relative_error"], ("C3", "C2", "C4")):
            ax.axhline(target * abs(mean), color=colour, lw=0.8, ls=":",
                       label=f"{100 * target:g}% of <delta> = {mean:.3g}")
        ax.set_xlabel("averaging window [time]")
        ax.set_ylabel("error of <delta> [sigma1]")
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "statistics not available", ha="center", transform=ax.transAxes)
    ax.set_title("the error bar of <delta> against the window", fontsize=10)

    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save(fig, out)


if __name__ == "__main__":
    main(sys.argv)
