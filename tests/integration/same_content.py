"""Are two HDF5 files (checkpoints, trajectory segments) the same in content, bit for bit?

usage: same_content.py A.h5 B.h5 [--skip NAME,...]
Every dataset (compared as raw bytes, so NaNs and signed zeros count) and every attribute
must be present in both and equal. Prints the first differences; exit 0 only if identical.
"""
import sys

import h5py
import numpy as np


def items(f):
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out["D:" + name] = obj[()]
        for k, v in obj.attrs.items():
            out["A:%s@%s" % (name, k)] = v

    for k, v in f.attrs.items():
        out["A:/@" + k] = v
    f.visititems(visit)
    return out


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def main():
    skip = set()
    if "--skip" in sys.argv:
        skip = set(sys.argv[sys.argv.index("--skip") + 1].split(","))
    with h5py.File(sys.argv[1], "r") as fa, h5py.File(sys.argv[2], "r") as fb:
        ia, ib = items(fa), items(fb)
    diffs = []
    for k in sorted(set(ia) | set(ib)):
        if k.split("/")[-1].split("@")[-1] in skip:
            continue
        if k not in ia or k not in ib:
            diffs.append("%s only in %s" % (k, sys.argv[1] if k in ia else sys.argv[2]))
        elif not same(ia[k], ib[k]):
            diffs.append("%s differs" % k)
    for d in diffs[:10]:
        print("  " + d)
    sys.exit(1 if diffs else 0)


main()
