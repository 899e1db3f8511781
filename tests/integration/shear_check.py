"""Checks a finished `demq-engine run` job directory through its files, read with h5py.

usage: shear_check.py small|large|dilute JOB_DIR [OTHER_JOB_DIR]

small : the stroboscopic trajectory is H5MD 1.1 with the documented layout; the cycle-averaged
        pressure stays within +-5% of the target after the first cycle; the boundary disks are
        exactly at their reference positions (relative to H) in every frame; sigma_xy changes
        sign with the strain in the high-resolution cycle; phi rises over the first cycles
        (compaction); and, given the large-Gamma job as OTHER_JOB_DIR, the one-cycle
        displacement is much smaller than at large Gamma.
Prints its figures and "N passed, N failed" last; exit status 0 only if nothing failed.
"""
import glob
import json
import sys

import h5py
import numpy as np

passed = failed = 0


def check(cond, what):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print("FAILED:", what)


def strobe(job):
    """The stroboscopic segments concatenated: positions, observables, parameters."""
    segs = sorted(glob.glob(job + "/traj/strobe-*.h5"))
    pos, obs, first = [], {}, []
    params = None
    for s in segs:
        with h5py.File(s, "r") as f:
            check(list(f["h5md"].attrs["version"]) == [1, 1], s + ": H5MD version 1.1")
            check(int(f["particles/all/box"].attrs["dimension"]) == 2, s + ": dimension 2")
            first.append(int(f["demq"].attrs["first_frame"]))
            pos.append(np.array(f["particles/all/position/value"]))
            for k in f["observables"]:
                obs.setdefault(k, []).append(np.array(f["observables"][k]["value"]))
            params = dict(f["parameters"].attrs)
            boundary = np.array(f["particles/all/boundary"]).astype(bool)
            radius = np.array(f["particles/all/radius"])
    counts = np.cumsum([0] + [len(p) for p in pos])[:-1]
    check(list(counts) == first, "segments are contiguous: first frames %s" % first)
    return (np.concatenate(pos), {k: np.concatenate(v) for k, v in obs.items()}, params,
            boundary, radius)


def main():
    mode, job = sys.argv[1], sys.argv[2]
    params_json = json.load(open(job + "/params.json"))
    result = json.load(open(job + "/result.json"))
    progress = json.load(open(job + "/progress"))
    check(progress["state"] == "finished" and progress["cycle"] == params_json["cycles"],
          "progress says finished at the last cycle: %s" % progress)
    pos, obs, par, boundary, radius = strobe(job)
    cycles = params_json["cycles"]
    n = params_json["n"]
    check(pos.shape == (cycles + 1, n, 2), "positions shape %s" % (pos.shape,))
    check(list(obs["cycle"]) == list(range(cycles + 1)), "one frame per cycle, 0..%d" % cycles)
    check(np.all(obs["gamma"] == 0.0), "stroboscopic frames at gamma = 0")
    check(result["cycles"] == cycles, "result.json cycles")

    # boundary disks: x exactly the reference, y exactly yc + Y H / H0 (the drive's expression;
    # frame 0 is the packing itself, not yet driven)
    H0, yc = par["H0"], par["yc"]
    x0, y0 = pos[0, boundary, 0], pos[0, boundary, 1]
    worst = 0
    for t in range(1, cycles + 1):
        h = obs["H"][t] / H0
        ok_x = pos[t, boundary, 0] == x0
        ok_y = pos[t, boundary, 1] == yc + (y0 - yc) * h
        worst = max(worst, int(np.sum(~(ok_x & ok_y))))
    print("  boundary disks: %d; frames with a disk off its reference: worst %d disks"
          % (boundary.sum(), worst))
    check(worst == 0, "boundary disks exactly at their reference positions at gamma = 0")

    if mode == "dilute":
        dx2 = obs["dx2"][1:]
        print("  dilute: Dx2(1) per cycle", dx2)
        check(np.all(dx2 == 0.0), "no non-affine motion in a dilute cell")
        check(np.all(pos[1:, ~boundary] == pos[0, ~boundary]), "mobile disks did not move")
    if mode != "small":
        report()
        return

    target = params_json["pressure"]
    pm = obs["pressure_cycle_mean"]
    dev = pm[2:] / target - 1.0
    print("  cycle-mean pressure / target, cycles 1..%d: %s" % (cycles, np.round(pm[1:] / target, 4)))
    print("  after the first cycle: largest deviation %.2f%% (band +-5%%)" % (100 * abs(dev).max()))
    check(abs(dev).max() <= 0.05, "cycle-mean pressure within +-5% after the first cycle")

    # the pressure band (engine 0.3.0): every cycle within +-10% at every step and +-3% at the
    # frames (MODEL.md 5; N = 256 reaches it too, docs/shear.md), and result.json's summary is
    # the trajectory's per-cycle band
    lo, hi = obs["pressure_cycle_min"], obs["pressure_cycle_max"]
    p05, p95 = obs["pressure_cycle_p05"], obs["pressure_cycle_p95"]
    check(np.all(np.isnan([lo[0], hi[0], p05[0], p95[0]])), "frame 0 has no cycle band")
    check(np.all((lo[1:] <= p05[1:]) & (p05[1:] <= p95[1:]) & (p95[1:] <= hi[1:])),
          "min <= p05 <= p95 <= max in every cycle")
    print("  in-cycle band / target: %.4f .. %.4f (cycle 1: %.4f .. %.4f); frames %.4f .. %.4f"
          % (lo[1:].min() / target, hi[1:].max() / target, lo[1] / target, hi[1] / target,
             obs["pressure"][1:].min() / target, obs["pressure"][1:].max() / target))
    check(lo[1:].min() >= 0.9 * target and hi[1:].max() <= 1.1 * target,
          "pressure within +-10% at every step of every cycle")
    check(np.all(abs(obs["pressure"][1:] / target - 1.0) <= 0.03),
          "pressure within +-3% at every stroboscopic frame")
    band = result["pressure_band"]
    ic, fr = band["in_cycle"], band["frames"]
    check(band["target"] == target and ic["min"] == lo[1:].min() and ic["max"] == hi[1:].max()
          and ic["n_cycles"] == cycles and ic["n_cycles_within"] == cycles
          and ic["min"] <= ic["p001"] <= ic["p05"] <= ic["p50"] <= ic["p95"] <= ic["p999"]
          <= ic["max"], "result.json in-cycle band %s" % ic)
    check(fr["min"] == obs["pressure"][1:].min() and fr["max"] == obs["pressure"][1:].max()
          and fr["n_frames"] == cycles and fr["n_frames_within"] == cycles,
          "result.json frame band %s" % fr)

    phi = obs["phi"]
    print("  phi(t_w): t=1 %.5f, t=5 %.5f, t=10 %.5f, last %.5f" % (phi[1], phi[5], phi[10], phi[-1]))
    check(phi[10] > phi[1] + 1e-4 and phi[-1] > phi[1] + 1e-4,
          "phi rises over the first cycles at small Gamma (compaction)")

    hires = sorted(glob.glob(job + "/traj/hires-c*.h5"))
    check(len(hires) == len(params_json["hires_cycles"]), "one file per hires cycle")
    with h5py.File(hires[0], "r") as f:
        g = np.array(f["observables/gamma/value"])
        sxy = np.array(f["observables/sigma_xy/value"])
        hpos = np.array(f["particles/all/position/value"])
    G = params_json["gamma"]
    k_max, k_min = int(np.argmax(g)), int(np.argmin(g))
    print("  hires cycle: %d frames, gamma %.4f..%.4f, sigma_xy at +Gamma %.3e, at -Gamma %.3e"
          % (len(g), g.min(), g.max(), sxy[k_max], sxy[k_min]))
    check(abs(g.max() - G) < 1e-12 and abs(g.min() + G) < 1e-12, "hires reaches +-Gamma")
    steps = np.diff(g[: k_max + 1])
    check(len(steps) > 2 and np.allclose(steps[:-1], 0.002, rtol=0.05)
          and 0 < steps[-1] < 0.002 * 1.05, "hires frames every delta gamma = 0.002")
    check(sxy[k_max] * sxy[k_min] < 0, "sigma_xy changes sign with the strain")
    c = params_json["hires_cycles"][0]
    check(np.array_equal(hpos[0], pos[c]) and np.array_equal(hpos[-1], pos[c + 1]),
          "hires cycle starts and ends on the stroboscopic frames")

    if len(sys.argv) > 3:
        _, obs_l, _, _, _ = strobe(sys.argv[3])
        small = np.median(obs["dx2"][2:])
        large = np.median(obs_l["dx2"][2:])
        print("  Dx2(1) median: small Gamma %.3e, large Gamma %.3e, ratio %.2e"
              % (small, large, small / large))
        check(small < 0.05 * large, "one-cycle displacement much smaller at small Gamma")
    report()


def report():
    print("%d passed, %d failed" % (passed, failed))
    sys.exit(1 if failed else 0)


main()
