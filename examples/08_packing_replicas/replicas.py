"""Replicas of one scene point (a sweep over seeds): their scatter against their error bars.

    /usr/bin/python3 replicas.py SWEEP_DIR

Reads every run file of SWEEP_DIR/runs and SWEEP_DIR/collected.csv (dilatancy-fit collect).
Per estimator of <delta>: the replicas' mean, their standard deviation, the mean reported
error and chi^2/(n-1) = sum((x - mean)^2 / error^2) / (n - 1), whose square root is the factor
by which the reported errors are too small (1 if they are right), with its 95 % interval
(Wilson-Hilferty quantiles of chi^2). Then how much of the scatter follows the packing's rest
height Ly(0): <delta> = Ly(t) - Ly(0) carries the reference height's scatter (docs/reduction.md).
"""
import csv
import math
import pathlib
import sys

import h5py
import numpy as np


def chi2_quantile(p, k):
    z = {0.025: -1.959964, 0.975: 1.959964}[p]
    return k * (1 - 2 / (9 * k) + z * math.sqrt(2 / (9 * k))) ** 3


def factor(values, errors, dof):
    chi2 = float(np.sum((values - values.mean()) ** 2 / errors**2))
    return chi2 / dof, math.sqrt(chi2 / dof), math.sqrt(chi2 / chi2_quantile(0.975, dof)), \
        math.sqrt(chi2 / chi2_quantile(0.025, dof))


def main():
    directory = pathlib.Path(sys.argv[1])
    table = {row["file"]: row for row in csv.DictReader(open(directory / "collected.csv"))}
    runs = []
    for name, row in table.items():
        with h5py.File(directory / name, "r") as run:
            observed, reduced = run["observables"].attrs, run["reduction"].attrs
            runs.append(dict(seed=int(row["seed"]), rest_height=float(row["rest_height"]),
                             run=observed["mean_delta_second_half"],
                             run_error=observed["mean_delta_block_error"],
                             reduce=reduced["mean_delta"], reduce_error=reduced["mean_delta_error"],
                             tau_error=reduced["mean_delta_error_tau"],
                             transient_end=float(row["transient_end"]), f_peak=float(row["f_peak"])))
    runs.sort(key=lambda r: r["seed"])
    n = len(runs)
    if n < 3:
        sys.exit(f"{directory}: {n} replicas; at least 3 are needed")
    column = lambda key: np.array([r[key] for r in runs])

    print("| seed | Ly(0) | `run`: second half, 10-block error | `reduce`: MSER steady part, block error"
          " | `reduce`: τ_int error | transient_end | f_peak |")
    print("|---|---|---|---|---|---|---|")
    for r in runs:
        print(f"| {r['seed']} | {r['rest_height']:.4f} | {r['run']:.3f} ± {r['run_error']:.3f} | "
              f"{r['reduce']:.3f} ± {r['reduce_error']:.3f} | {r['tau_error']:.3f} | "
              f"{r['transient_end']:.1f} | {r['f_peak']:.3f} |")
    print()
    print("| estimator | mean ⟨δ⟩ | mean error | replica s.d. | χ²/(n−1) | factor sqrt(χ²/(n−1)), 95 % interval |")
    print("|---|---|---|---|---|---|")
    for label, key, error in [("`run`: second half, 10 blocks", "run", "run_error"),
                              ("`reduce`: MSER + block averaging", "reduce", "reduce_error"),
                              ("`reduce`: τ_int (Sokal)", "reduce", "tau_error")]:
        x, e = column(key), column(error)
        ratio, f, low, high = factor(x, e, n - 1)
        print(f"| {label} | {x.mean():.3f} ± {x.std(ddof=1) / math.sqrt(n):.3f} | {e.mean():.3f} | "
              f"{x.std(ddof=1):.3f} | {ratio:.2f} | **{f:.2f}** ({low:.2f}–{high:.2f}) |")

    height, delta, error = column("rest_height"), column("reduce"), column("reduce_error")
    offset = height - height.mean()
    slope = float(np.sum(offset * (delta - delta.mean())) / np.sum(offset**2))
    residual = delta - delta.mean() - slope * offset
    residual_sd = math.sqrt(float(np.sum(residual**2)) / (n - 2))
    slope_error = residual_sd / math.sqrt(float(np.sum(offset**2)))
    steady = height + delta
    print()
    print(f"Ly(0): mean {height.mean():.4f}, s.d. {height.std(ddof=1):.4f}; "
          f"correlation with <delta> (reduce) {np.corrcoef(height, delta)[0, 1]:.2f}")
    print(f"slope d<delta>/dLy(0) = {slope:.2f} ± {slope_error:.2f}; residual s.d. {residual_sd:.3f}, "
          f"factor {factor(residual, error, n - 2)[1]:.2f}")
    print(f"steady height Ly(0) + <delta>: mean {steady.mean():.4f}, s.d. {steady.std(ddof=1):.4f}, "
          f"factor {factor(steady, error, n - 1)[1]:.2f}")


main()
