#!/usr/bin/python3
"""analyze_check.py JOB TRANSIENT: analysis.h5 and analysis-cycles.csv of JOB against its
trajectory. phi and Dx2(1) must equal the run's own observables (/observables/phi of frame
t_w, /observables/dx2 of frame t_w + 1, which holds the cycle that ends there) bit for bit;
M, alpha_2, P(d_x > 3), the coarse-grained Dr_i^2, the MSD, G_s and the smoothing are
recomputed here from the positions with numpy."""
import csv, glob, math, sys

import h5py
import numpy as np

job, transient = sys.argv[1], float(sys.argv[2])
segs = sorted(glob.glob(job + "/traj/strobe-*.h5"))
pos = np.concatenate([h5py.File(s, "r")["particles/all/position/value"][()] for s in segs])
phi = np.concatenate([h5py.File(s, "r")["observables/phi/value"][()] for s in segs])
tdx2 = np.concatenate([h5py.File(s, "r")["observables/dx2/value"][()] for s in segs])
f0 = h5py.File(segs[0], "r")
mob = f0["particles/all/boundary"][()] == 0
gamma = f0["parameters"].attrs["gamma"]
a = h5py.File(job + "/analysis.h5", "r")
c = a["cycles"]
T = len(phi)
fails = []


def check(cond, what):
    if not cond:
        fails.append(what)
        print("FAILED:", what)


check(a["demq"].attrs["format"] == b"demq-analysis" or a["demq"].attrs["format"] == "demq-analysis",
      "format tag")
check(a["demq"].attrs["n_frames"] == T and len(c["t_w"]) == T, "one row per frame")
check(np.array_equal(c["phi"][()], phi), "phi equals /observables/phi")
dx2 = c["dx2"][()]
check(np.array_equal(dx2[:-1], tdx2[1:]) and np.isnan(dx2[-1]), "dx2 equals /observables/dx2")

# the pressure band (engine 0.3.0): the trajectory's per cycle, and its summary against P
for k in ("pressure_cycle_min", "pressure_cycle_p05", "pressure_cycle_p95", "pressure_cycle_max"):
    tv = np.concatenate([h5py.File(s, "r")["observables/%s/value" % k][()] for s in segs])
    check(np.array_equal(c[k][()], tv, equal_nan=True) and np.isnan(tv[0]),
          "%s equals the trajectory's" % k)
P = c.attrs["pressure_target"]
lo, hi = c["pressure_cycle_min"][1:], c["pressure_cycle_max"][1:]
print("  pressure band of the run: %+.2f%% .. %+.2f%% (%d of %d cycles within 10%%)"
      % (100 * c.attrs["pressure_band_lo"], 100 * c.attrs["pressure_band_hi"],
         c.attrs["pressure_band_n_cycles_within"], c.attrs["pressure_band_n_cycles"]))
check(c.attrs["pressure_band_lo"] == lo.min() / P - 1
      and c.attrs["pressure_band_hi"] == hi.max() / P - 1 and c.attrs["pressure_band_n_cycles"] == len(lo)
      and c.attrs["pressure_band_n_cycles_within"] == np.sum((lo >= 0.9 * P) & (hi <= 1.1 * P)),
      "/cycles@pressure_band_* summarise the per-cycle band")
print("  phi, dx2: equal to the trajectory's bit for bit over %d frames" % T)

# CSV: the same numbers (%.17g round-trips)
rows = list(csv.DictReader(open(job + "/analysis-cycles.csv")))
check(len(rows) == T, "CSV rows")
for name in ("phi", "dx2", "dx2_s15", "M", "M_s50", "p_dx_gt3", "alpha2", "cluster"):
    col = np.array([float(r[name]) for r in rows])
    check(np.array_equal(col, c[name][()], equal_nan=True), "CSV column %s" % name)

# one-cycle quantities from the positions
x = pos[:, mob, 0]
y = pos[:, mob, 1]
dx, dy = np.diff(x, axis=0), np.diff(y, axis=0)
check(np.allclose(dx2[:-1], (dx**2).mean(axis=1), rtol=1e-13, atol=0), "dx2 from positions")
m = -(dx[:-1] * dx[1:]).mean(axis=1) / (dx[1:] ** 2).mean(axis=1)
check(np.allclose(c["M"][1:-1], m, rtol=1e-10, atol=1e-14), "M (x components)")
r2 = dx**2 + dy**2
a2 = (r2**2).mean(axis=1) / (2 * r2.mean(axis=1) ** 2) - 1
check(np.allclose(c["alpha2"][:-1], a2, rtol=1e-10), "alpha2")
p3 = (np.abs(dx) > 3 * np.sqrt((dx**2).mean(axis=1))[:, None]).mean(axis=1)
check(np.array_equal(c["p_dx_gt3"][:-1], p3), "P(d_x > 3)")
s15 = np.convolve(dx2[:-1], np.ones(15) / 15, mode="valid")  # centres 7 .. T - 9
check(np.allclose(c["dx2_s15"][7:7 + len(s15)], s15, rtol=1e-12), "dx2_s15 window t-7..t+7")
check(np.isnan(c["dx2_s15"][:7]).all(), "dx2_s15 NaN where the window does not fit")

# coarse-grained displacement, t_f = 15
tf = 15
cg = np.full(T, np.nan)
for t in range(tf - 1, T - tf):
    ux = (x[t - tf + 1:t + 1].sum(axis=0) - x[t + 1:t + tf + 1].sum(axis=0)) / tf
    uy = (y[t - tf + 1:t + 1].sum(axis=0) - y[t + 1:t + tf + 1].sum(axis=0)) / tf
    cg[t] = (ux**2 + uy**2).mean()
check(np.allclose(c["dr2_cg"][()], cg, rtol=1e-10, equal_nan=True), "coarse-grained Dr^2")
# clustering level: per cycle the round(5%) largest Dr_i^2 (ties: lower index), components of
# the labelled disks in contact (r_ij < R_i + R_j) at that frame, largest / number labelled;
# and the map: 40 bins of x across the cell, mean Dr_i^2 / the 100-cycle window's mean
rad = f0["particles/all/radius"][()][mob]
L, xc = f0["parameters"].attrs["L"], f0["parameters"].attrs["xc"]
m_lab = int(math.floor(0.05 * mob.sum() + 0.5))
level = np.full(T, np.nan)
cg_all = {}
for t in range(tf - 1, T - tf):
    ux = (x[t - tf + 1:t + 1].sum(axis=0) - x[t + 1:t + tf + 1].sum(axis=0)) / tf
    uy = (y[t - tf + 1:t + 1].sum(axis=0) - y[t + 1:t + tf + 1].sum(axis=0)) / tf
    v = ux**2 + uy**2
    cg_all[t] = v
    lab = sorted(range(len(v)), key=lambda i: (-v[i], i))[:m_lab]
    parent = list(range(m_lab))
    def find(a):
        while parent[a] != a:
            a = parent[a]
        return a
    for a_ in range(m_lab):
        for b_ in range(a_ + 1, m_lab):
            i, j = lab[a_], lab[b_]
            if (x[t, i] - x[t, j]) ** 2 + (y[t, i] - y[t, j]) ** 2 < (rad[i] + rad[j]) ** 2:
                parent[find(a_)] = find(b_)
    sizes = np.bincount([find(a_) for a_ in range(m_lab)])
    level[t] = sizes.max() / m_lab
check(np.array_equal(level, c["cluster"][()], equal_nan=True), "clustering level recomputed")
sm = a["stmap/value"][()]
win = np.nanmean(cg[:100])
worst = 0.0
for t, v in cg_all.items():
    b = np.clip(np.floor((x[t] - (xc - L / 2)) / L * 40), 0, 39).astype(int)
    for k in range(40):
        if (b == k).any():
            worst = max(worst, abs(v[b == k].mean() / win - sm[t, k]) / (v[b == k].mean() / win))
        else:
            check(np.isnan(sm[t, k]), "map bin without disks is NaN")
# the map is a mean of the coarse-grained Dr_i^2, which carry the cancellation of 15 positions
# minus 15 positions (checked to rtol 1e-10 above): the same tolerance
check(worst < 1e-10, "spatio-temporal map recomputed (worst %.2g)" % worst)
check(np.allclose(a["clustering/level"][()], [np.nanmean(level[:100])], rtol=1e-14, atol=0),
      "window level")
hist = a["voronoi/hist"][()]
check((hist.sum(axis=1) == mob.sum()).all(), "Voronoi histogram counts every mobile disk")
lv = c["cluster"][()]
ok = ~np.isnan(cg)
check((~np.isnan(lv) == ok).all() and (lv[ok] > 0).all() and (lv[ok] <= 1).all(),
      "clustering level in (0, 1] where defined")
print("  coarse-grained Dr^2 on cycles %d..%d; clustering level %.3f..%.3f"
      % (tf - 1, T - tf - 1, np.nanmin(lv), np.nanmax(lv)))

# MSD
o, lags, v = a["msd/origin"][()], a["msd/lag"][()], a["msd/value"][()]
worst = 0.0
for i, t0 in enumerate(o):
    for j, l in enumerate(lags):
        if t0 + l < T:
            want = (((x[t0 + l] - x[t0]) ** 2 + (y[t0 + l] - y[t0]) ** 2)).mean()
            worst = max(worst, abs(v[i, j] - want) / want)
        else:
            check(np.isnan(v[i, j]), "MSD NaN beyond the last frame")
check(worst < 1e-12, "MSD from positions (worst %.2g)" % worst)

# G_s over t_w Gamma >= transient, normalised per cycle
g = a["vanhove"]
w = g.attrs["bin_width"]
sel = [t for t in range(T - 1) if t * gamma >= transient]
d = np.concatenate([np.abs(dx[t]) / math.sqrt((dx[t] ** 2).mean()) for t in sel])
h, _ = np.histogram(d, bins=len(g["count"]), range=(0, w * len(g["count"])))
check(np.array_equal(h, g["count"][()].astype(int)), "G_s counts")
check(abs((g["density"][()] * w).sum() - 1) < 1e-12, "G_s integrates to 1")
print("  G_s: %d cycles (t_w %d..%d), %d values, xi = %s" %
      (g.attrs["n_cycles"], sel[0], sel[-1], len(d), g.attrs["xi"]))

# the tail estimator (engine 0.3.0) and G_s without rattlers: the rattlers the analysis finds
# from positions are the run's (its /observables/rattler_fraction of the same frames)
rf = np.concatenate([h5py.File(s, "r")["observables/rattler_fraction/value"][()] for s in segs])
nr = g["count_no_rattlers"][()]
print("  tail estimator xi %.4f +- %.4f (%d values), without rattlers %.4f +- %.4f; rattlers "
      "%.4f of the mobile disks (run: %.4f), %.3f of d_x > 3"
      % (g.attrs["xi_ml"], g.attrs["xi_ml_err"], g.attrs["ml_n_tail"],
         g.attrs["xi_ml_no_rattlers"], g.attrs["xi_ml_err_no_rattlers"],
         g.attrs["rattler_fraction"], rf[sel].mean(), g.attrs["tail_rattler_share"]))
check(np.isfinite(g.attrs["xi_ml"]) and g.attrs["xi_ml_err"] > 0, "tail estimator finite")
check(abs(g.attrs["rattler_fraction"] - rf[sel].mean()) < 1e-12,
      "the analysis' rattlers are the run's (fraction %r, run %r)"
      % (g.attrs["rattler_fraction"], rf[sel].mean()))
check(nr.sum() + g.attrs["n_over_no_rattlers"] == g.attrs["n_total_no_rattlers"]
      and g.attrs["n_total_no_rattlers"] == round(len(d) * (1 - rf[sel].mean())),
      "G_s without rattlers counts the non-rattlers")

# D2min: the reference frame is the first, so D2min(0) = 0
for k in a["d2min"]:
    dm = a["d2min"][k]["d2min"][()]
    check(dm[0] == 0 and (dm[1:] > 0).all(), "D2min of %s" % k)
    check(a["d2min"][k]["gamma"][0] == 0, "hires %s starts at gamma 0" % k)
print("  D2min over %s, max %.3g" % (list(a["d2min"]), max(a["d2min"][k]["d2min"][()].max() for k in a["d2min"])))

# Voronoi: the mean local phi is near phi
vphi = a["voronoi/phi_cells"][()]
fr = a["voronoi/frame"][()]
check(a["voronoi"].attrs["n_mobile_unbounded"] == 0, "every mobile cell bounded")
check(np.all(np.abs(vphi - phi[fr]) < 0.03), "Voronoi phi of the mobile cells near phi")
print("  Voronoi frames %s: mobile cells phi %s, phi %s" % (fr, vphi, phi[fr]))
sys.exit(1 if fails else 0)
