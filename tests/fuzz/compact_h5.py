#!/usr/bin/env python3
# Copies an HDF5 file into the smallest equivalent layout (libver latest, contiguous or compact
# datasets): a small fuzz seed with the same groups, datasets and attributes.
import sys, h5py, numpy as np
src, dst = h5py.File(sys.argv[1], 'r'), h5py.File(sys.argv[2], 'w', libver='latest')
def attrs(a, b):
    for k in a.attrs:
        b.attrs.create(k, a.attrs[k], dtype=a.attrs.get_id(k).dtype)
def copy(g, h):
    attrs(g, h)
    for name, obj in g.items():
        if isinstance(obj, h5py.Group):
            copy(obj, h.create_group(name))
        else:
            data = obj[()]
            d = h.create_dataset(name, data=data, dtype=obj.dtype)
            attrs(obj, d)
copy(src, dst)
