"""Helpers shared by the plotting scripts: tolerant reading and atomic PNG writing.

The scripts read datasets by name and ignore anything else in the file, so a file written by
a later version of dilatancy (more datasets, more attributes) still draws.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def usage(argv, what):
    if len(argv) != 3:
        sys.exit(f"usage: {os.path.basename(argv[0])} IN.h5 OUT.png   ({what})")
    return argv[1], argv[2]


def attr_text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def parameter_caption(h5, keys):
    """A one-line caption of the model parameters that are stored in the file."""
    params = h5.get("parameters")
    if params is None:
        return ""
    shown = []
    for key in keys:
        if key in params.attrs:
            v = params.attrs[key]
            shown.append(f"{key}={float(v):.4g}" if not isinstance(v, bytes) else f"{key}={attr_text(v)}")
    return "  ".join(shown)


def save(fig, out_png):
    """Write OUT.png.partial, then rename: a PNG under its final name is always complete."""
    partial = out_png + ".partial"
    fig.savefig(partial, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(partial, out_png)


MODEL_KEYS = ["C1", "C2", "phi", "sigma", "g", "c0", "c1", "alpha", "c2", "beta"]
