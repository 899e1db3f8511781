#!/usr/bin/env python3
"""Compares two LAMMPS data files (atom_style sphere, 2D) atom by atom, matched by id.

usage: compare_data.py OURS.data REFERENCE.data [--pos-tol T] [--vel-tol T]
Positions are compared unwrapped (x + ix * Lx), as a fraction of the box length: the largest
|dx| / L must be <= pos-tol. Velocities and spins are compared in relative norm:
|v - v_ref| / |v_ref| over all atoms <= vel-tol. Prints the figures; exit 0 only if all pass.
Plain Python (no numpy): it runs under any python3.
"""
import argparse
import math
import sys


def read(path):
    box, atoms, vel, section = {}, {}, {}, None
    with open(path) as f:
        lines = f.readlines()
    for raw in lines[1:]:
        line = raw.split("#")[0].strip()
        if not line:
            continue
        t = line.split()
        if len(t) == 4 and t[2] in ("xlo", "ylo", "zlo"):
            box[t[2][0]] = (float(t[0]), float(t[1]))
            continue
        if line in ("Atoms", "Velocities"):
            section = line
            continue
        if section == "Atoms":
            img = [int(v) for v in t[7:10]] if len(t) >= 10 else [0, 0, 0]
            atoms[int(t[0])] = (float(t[4]), float(t[5]), img[0], img[1], float(t[2]))
        elif section == "Velocities":
            vel[int(t[0])] = (float(t[1]), float(t[2]), float(t[6]))
    return box, atoms, vel


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ours")
    ap.add_argument("ref")
    ap.add_argument("--pos-tol", type=float, default=1e-9)
    ap.add_argument("--vel-tol", type=float, default=1e-8)
    a = ap.parse_args()
    box_a, at_a, v_a = read(a.ours)
    box_b, at_b, v_b = read(a.ref)
    if set(at_a) != set(at_b) or not at_a:
        print("FAILED: the files hold different atoms (%d vs %d)" % (len(at_a), len(at_b)))
        return 1
    lx = box_b["x"][1] - box_b["x"][0]
    ly = box_b["y"][1] - box_b["y"][0]
    for k in "xy":
        if any(abs(p - q) > 1e-12 * lx for p, q in zip(box_a[k], box_b[k])):
            print("FAILED: boxes differ: %s vs %s" % (box_a[k], box_b[k]))
            return 1
    dpos = 0.0
    for i, (x, y, ix, iy, d) in at_b.items():
        xa, ya, ixa, iya, da = at_a[i]
        if da != d:
            print("FAILED: atom %d diameter %r vs %r" % (i, da, d))
            return 1
        dpos = max(dpos, abs((xa + ixa * lx) - (x + ix * lx)) / lx,
                   abs((ya + iya * ly) - (y + iy * ly)) / ly)
    num_v = den_v = num_w = den_w = 0.0
    for i, (vx, vy, w) in v_b.items():
        vxa, vya, wa = v_a.get(i, (math.nan, math.nan, math.nan))
        num_v += (vxa - vx) ** 2 + (vya - vy) ** 2
        den_v += vx * vx + vy * vy
        num_w += (wa - w) ** 2
        den_w += w * w
    rel_v = math.sqrt(num_v / den_v) if den_v > 0 else math.sqrt(num_v)
    rel_w = math.sqrt(num_w / den_w) if den_w > 0 else math.sqrt(num_w)
    ok = dpos <= a.pos_tol and rel_v <= a.vel_tol and rel_w <= a.vel_tol and len(v_b) == len(at_b)
    print("atoms %d  max |dx|/L %.3e (tol %.0e)  velocity rel %.3e  spin rel %.3e (tol %.0e)  %s"
          % (len(at_b), dpos, a.pos_tol, rel_v, rel_w, a.vel_tol, "ok" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
