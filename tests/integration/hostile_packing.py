"""hostile_packing.py - packing files shaped to hurt a reader (issue 16 item 6), made from a good
one with h5py (Debian's /usr/bin/python3). Each keeps the good file's attributes unless said.
usage: hostile_packing.py GOOD.h5 KIND OUT.h5
  n-huge     the attribute n = 2^31 + 5 (the datasets hold the good file's 64 rows)
  sparse     n = 10^7, every dataset declared at that size but never written (a 40 kB file)
  sparse-gzip  the same, compressed in chunks of 64 rows of which only the first is written
             (its data in the file is not 0 bytes; found by fuzz_packing_fields)
  elink-fifo     /particles/radius an external link into a FIFO no process writes (made next
                 to OUT): opened, HDF5 blocked on it forever (found writing fuzz_packing_fields)
  external-fifo  /particles/radius with its data in that FIFO (external raw storage)
  short      n as in the file, /particles/position one row short
  rank3      /particles/position of shape n x 2 x 1
  text       /particles/radius of strings
  contacts   10^6 contact pairs declared (not written) for the good file's few disks
  far        particle 0 at x = 1e300 (its place in the box lost to rounding)
  far-image  particle 0 one box length left of the box with image counter 2^30 - 1 already
  fast       particle 0 at a speed of 1e300 (it leaves the box by 1e298 lengths in one step)
"""
import os
import sys

import h5py
import numpy as np

good, kind, out = sys.argv[1:4]
src = h5py.File(good, "r")
n = int(src.attrs["n"])
dst = h5py.File(out, "w")
for k, v in src.attrs.items():
    dst.attrs[k] = v


def copy_all(skip=()):
    for name in ("box",):
        dst.create_dataset(name, data=src[name][...])
    for group in ("particles", "contacts"):
        g = dst.create_group(group)
        for k in src[group]:
            if f"{group}/{k}" not in skip:
                g.create_dataset(k, data=src[group][k][...])


if kind == "n-huge":
    copy_all()
    dst.attrs["n"] = np.uint64(2**31 + 5)
elif kind in ("sparse", "sparse-gzip"):
    # 10^7 disks declared, their particle datasets never written (sparse), or only the good
    # file's 64 rows of them in the first gzip chunk (sparse-gzip)
    big = 10**7
    dst.attrs["n"] = np.uint64(big)
    dst.create_dataset("box", data=src["box"][...])
    p = dst.create_group("particles")
    for k in src["particles"]:
        d = src["particles"][k]
        shape = (big,) + d.shape[1:]
        if kind == "sparse":
            p.create_dataset(k, shape=shape, dtype=d.dtype)
        else:
            p.create_dataset(k, shape=shape, dtype=d.dtype, chunks=(64,) + d.shape[1:],
                             compression="gzip")
            p[k][:64] = d[...]
    c = dst.create_group("contacts")
    for k in src["contacts"]:
        c.create_dataset(k, data=src["contacts"][k][...])
elif kind in ("elink-fifo", "external-fifo"):
    fifo = os.path.join(os.path.dirname(os.path.abspath(out)), "nobody.fifo")
    if not os.path.exists(fifo):
        os.mkfifo(fifo)
    copy_all(skip=("particles/radius",))
    if kind == "elink-fifo":
        dst["particles/radius"] = h5py.ExternalLink(fifo, "/particles/radius")
    else:
        dst["particles"].create_dataset("radius", shape=(n,), dtype="f8",
                                        external=[(fifo, 0, 8 * n)])
elif kind == "short":
    copy_all(skip=("particles/position",))
    dst["particles"].create_dataset("position", data=src["particles/position"][:-1])
elif kind == "rank3":
    copy_all(skip=("particles/position",))
    dst["particles"].create_dataset("position", data=src["particles/position"][...][:, :, None])
elif kind == "text":
    copy_all(skip=("particles/radius",))
    dst["particles"].create_dataset("radius", data=np.array([b"one"] * n))
elif kind == "contacts":
    copy_all(skip=("contacts/pair", "contacts/spring"))
    dst["contacts"].create_dataset("pair", shape=(10**6, 2), dtype="u4")
    dst["contacts"].create_dataset("spring", shape=(10**6, 2), dtype="f8")
elif kind in ("far", "far-image"):
    copy_all(skip=("particles/position", "particles/image"))
    pos = src["particles/position"][...]
    img = src["particles/image"][...]
    box = src["box"][...]  # xlo, ylo, lx, ly
    if kind == "far":
        pos[0, 0] = 1e300
    else:
        pos[0, 0] = box[0] - 0.5 * box[2]
        img[0, 0] = -(2**30 - 1)
    dst["particles"].create_dataset("position", data=pos)
    dst["particles"].create_dataset("image", data=img)
elif kind == "fast":
    copy_all(skip=("particles/velocity",))
    vel = src["particles/velocity"][...]
    vel[0] = (1e300, -1e300)
    dst["particles"].create_dataset("velocity", data=vel)
else:
    sys.exit(f"unknown kind {kind}")
dst.close()
