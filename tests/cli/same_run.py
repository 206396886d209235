# same_run.py A.h5 B.h5: exit 0 when two complete run files hold the same results bit for bit:
# every dataset (same names, shapes, dtypes, bytes) and every attribute outside /provenance
# (the summary attributes of /observables, complete = 1, the parameters, units, descriptions).
# Left out: /provenance, which records the command lines (a resumed run appends its resume
# command lines there, docs/output.md "Resume"), and any other `command_line` attribute (the
# /reduction of `dilatancy-fit collect DIR` names its DIR). Prints what differs, one a line.
import sys

import h5py
import numpy as np


def contents(path):
    datasets, attributes = {}, {}

    def record_attributes(name, obj):
        for key, value in obj.attrs.items():
            if key == "command_line":  # e.g. /reduction's, written by dilatancy-fit collect DIR
                continue
            # An empty list is stored as a null dataspace, which h5py reads as h5py.Empty.
            if isinstance(value, h5py.Empty):
                value = np.array(str(value.dtype))
            attributes[f"{name}@{key}"] = np.asarray(value)

    def visit(name, obj):
        if name == "provenance" or name.startswith("provenance/"):
            return
        if isinstance(obj, h5py.Dataset):
            datasets[name] = obj[()]
        record_attributes(name, obj)

    with h5py.File(path, "r") as f:
        record_attributes("/", f)
        f.visititems(visit)
    return datasets, attributes


def same(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


(da, aa), (db, ab) = contents(sys.argv[1]), contents(sys.argv[2])
bad = sorted(set(da) ^ set(db)) + sorted(set(aa) ^ set(ab))
bad += [n for n in sorted(set(da) & set(db)) if not same(da[n], db[n])]
bad += [n for n in sorted(set(aa) & set(ab)) if not same(aa[n], ab[n])]
for n in bad:
    print(f"  differs: {n}")
if not bad and aa.get("/@complete") != 1:
    print("  not complete")
    bad.append("/@complete")
if not bad and len(da) < 20:
    print(f"  only {len(da)} datasets: not a run file")
    bad.append("datasets")
sys.exit(1 if bad else 0)
