#!/usr/bin/python3
"""The universal curve delta±/delta_c against u = U/U_c, with the near-fold expansion.

usage: universal.py UNIVERSAL.h5 OUT.png     (from `dilatancy-model universal --out`)
"""
import sys

import h5py

from _common import plt, save, usage


def main(argv):
    src, out = usage(argv, "universal curve")
    with h5py.File(src, "r") as h5:
        g = h5["universal"]
        u = g["u"][()]
        plus, minus = g["delta_plus_over_delta_c"][()], g["delta_minus_over_delta_c"][()]
        fold_plus = g["near_fold_plus"][()] if "near_fold_plus" in g else None
        fold_minus = g["near_fold_minus"][()] if "near_fold_minus" in g else None

    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(u, plus, "C0-", lw=2, label=r"$\delta_+/\delta_c$")
    ax.plot(u, minus, "C3-", lw=2, label=r"$\delta_-/\delta_c$")
    ax.plot(u, 3 ** 0.5 * u ** 1.5, "k:", lw=1, label=r"$\sqrt{3}\,u^{3/2}$ (large $u$)")
    if fold_plus is not None:
        near = u < 1.5
        ax.plot(u[near], fold_plus[near], "C0--", lw=1, label=r"$1 \pm \sqrt{5(u-1)/3}$")
        ax.plot(u[near], fold_minus[near], "C3--", lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$u = U/U_c$")
    ax.set_ylabel(r"$\delta/\delta_c$")
    ax.set_title("universal curve of the balance cubic (no free parameter)", fontsize=11)
    ax.legend(fontsize=8)
    save(fig, out)


if __name__ == "__main__":
    main(sys.argv)
