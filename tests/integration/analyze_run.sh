#!/usr/bin/env bash
# demq-engine analyze on a small real job (N = 256, 40 cycles at Gamma = 0.1, I = 2e-3, two
# high-resolution cycles, segments of 10 frames): analyze_check.py compares analysis.h5 and the
# CSV with the trajectory's own observables (phi, Dx2(1)) and recomputes the rest with numpy;
# then a job still running (a .tmp segment, no result.json), and the exit statuses of bad
# input: no directory, no trajectory, a missing segment, a file that is not HDF5, usage.
# usage: analyze_run.sh DEMQ_ENGINE
set -uo pipefail
engine=$(readlink -f "$1")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py and numpy
work=$(mktemp -d /tmp/dqa.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"

expect 0 "" -- "$engine" jam --mu 0.1 --seed 1 --n 256 --output p256.h5
expect 0 "" -- "$engine" run --job-dir job --mu 0.1 --seed 1 --n 256 --packing p256.h5 \
  --inertial-number 2e-3 --gamma 0.1 --cycles 40 --hires-cycles 3,20 --segment-frames 10
# --transient 1: G_s, the stationary MSD and the late clustering level from t_w = 10
expect 0 "" -- "$engine" analyze --job-dir job --transient 1
cat out.txt
if "$py" "$here/analyze_check.py" job 1; then ok; else bad "analyze_check.py job"; fi

# a job still running: complete segments only, a .tmp is ignored, is_complete false
cp -r job running
rm running/result.json running/traj/strobe-000040.h5
head -c 1000 job/traj/strobe-000030.h5 >running/traj/strobe-000040.h5.tmp
expect 0 "" -- "$engine" analyze --job-dir running
grep -q '"n_frames":40,' out.txt && grep -q '"is_complete":false' out.txt && ok ||
  bad "running job: $(cat out.txt)"
"$py" - <<'PY' && ok || bad "running job: analysis.h5"
import h5py, numpy as np
a = h5py.File("running/analysis.h5", "r")
assert a["/demq"].attrs["n_frames"] == 40 and a["/demq"].attrs["is_complete"] == 0
assert np.isnan(a["/cycles/dx2"][-1]) and np.isnan(a["/cycles/dr2_cg"][-15:]).all()
print("  running job: 40 frames analysed, last dx2 and last 15 dr2_cg NaN")
PY

# too few frames for the windows: NaN and said so
mkdir -p short/traj
cp job/traj/strobe-000000.h5 short/traj/
expect 0 "" -- "$engine" analyze --job-dir short
grep -q "fewer than 2 t_f frames" out.txt && ok || bad "short job: $(cat out.txt)"

# the sweep level: copies of the real analysis.h5 made into five Gamma with known phi_f,
# compaction rates, G_s tails and MSD growth (the rules' answers computed by hand in
# test_sweep.c's way), two seeds at one point, then analyze-sweep and its files; 40 cycles are
# too short for the transient t_w Gamma >= 20 at every Gamma: warned, the last half fitted
"$py" - <<'PY' && ok || bad "making the synthetic sweep"
import h5py, os, shutil, numpy as np
pts = [(0.01, 0.84, 3.0, 1.1, 3e-6), (0.02, 0.85, 2.5, 1.5, 2e-6), (0.05, 0.86, 2.0, 3.0, 1e-6),
       (0.1, 0.845, 1.2, 5.0, -1e-6), (0.2, 0.83, 0.6, 10.0, -2e-6)]
for k, (g, pf, xi, ratio, rate) in enumerate(pts):
    for seed in (1, 2) if k == 2 else (1,):
        d = "sw/g%d-s%d" % (k, seed)
        os.makedirs(d)
        shutil.copy("job/analysis.h5", d)
        with h5py.File(d + "/analysis.h5", "r+") as f:
            f["parameters"].attrs["gamma"] = g
            f["parameters"].attrs["seed"] = float(seed)
            n = len(f["cycles/phi"])
            last = -(-n // 10)  # phi_f: the mean over the last ceil(n / 10) frames is pf
            phi = pf + rate * (np.arange(n) - (n - (last + 1) / 2))
            phi[0] = 0.84
            f["cycles/phi"][...] = phi
            b = (np.arange(len(f["vanhove/count"])) + 0.5) * 0.1
            c = np.floor(1e5 * np.exp(-b / xi))
            f["vanhove/count"][...] = c
            f["vanhove"].attrs["n_total"] = c.sum()
            f["vanhove"].attrs["n_over"] = 0.0
            del f["msd/lag"], f["msd/stationary_mean"], f["msd/stationary_n_origins"]
            # MSD ~ t^log10(ratio) from lag 10 on: the exponent Gamma_C^MSD reads is log10(ratio)
            f["msd/lag"] = np.array([1, 10, 100, 1000], dtype=np.uint64)
            f["msd/stationary_mean"] = np.array([0.01, 0.1, 0.1 * ratio, 0.1 * ratio**2])
            f["msd/stationary_n_origins"] = np.array([5, 5, 5, 5], dtype=np.uint64)
PY
expect 0 "mu 0.1, Gamma 0.2: a run of 40 cycles does not leave" -- "$engine" analyze-sweep \
  --output swout sw/g0-s1 sw/g1-s1 sw/g2-s1 sw/g2-s2 sw/g3-s1 sw/g4-s1
cat out.txt err.txt
grep -q "a point has only 1 seed: no seed-bootstrap interval" err.txt &&
  grep -q '"n_points_transient_short":5' out.txt && ok || bad "analyze-sweep warnings: $(cat err.txt out.txt)"
"$py" - <<'PY' && ok || bad "analyze-sweep results"
import csv, h5py, numpy as np
rows = list(csv.DictReader(open("swout/sweep.csv")))
s = h5py.File("swout/sweep.h5", "r")
assert len(rows) == 5 and len(s["points/mu"]) == 5, rows
g = {float(r["gamma"]): r for r in rows}
assert g[0.05]["n_jobs"] == "2", g[0.05]
st = s["state"]
assert len(st["mu"]) == 1
print("  state: Gamma_opt %g, Gamma_nc %.5f, Gamma_C %.5f, Gamma_ela %g; xi %s" % (
    st["gamma_opt"][0], st["gamma_nc"][0], st["gamma_c"][0], st["gamma_ela"][0],
    np.round(s["points/xi"][()], 3)))
assert st["gamma_opt"][0] == 0.05 and st["gamma_ela"][0] == 0.02
assert abs(st["gamma_nc_phi0"][0] - (0.1 + 0.1 * 0.005 / 0.015)) < 1e-12
assert abs(st["gamma_nc"][0] - 0.075) < 1e-9, st["gamma_nc"][0]  # the rate: 1e-6 -> -1e-6
assert st["is_boot"][0] == 0 and np.isnan(st["gamma_nc_p16"][0]) and st["n_seeds_min"][0] == 1
assert (s["points/is_transient_cut"][()] == 0).all() and (s["points/fit_start"][()] == 20).all()
assert abs(s["points/rate"][0] - 3e-6) < 1e-12 and s["demq"].attrs["format_version"] == 3
# the cross-checks of Gamma_C (format 3): the MSD exponent log10(ratio) rises through 0.9
# between Gamma 0.1 (log10 5) and 0.2 (1); the job's hires cycle 20 is at its fit start (20):
# a D2min ratio at every point; the same real Dx2(1) at every point: one aging slope
al = s["points/msd_alpha"][()]
assert np.allclose(al, np.log10([1.1, 1.5, 3.0, 5.0, 10.0]), atol=1e-12), al
want = 0.1 + 0.1 * (0.9 - np.log10(5.0)) / (1.0 - np.log10(5.0))
assert abs(st["gamma_c_msd"][0] - want) < 1e-12, (st["gamma_c_msd"][0], want)
assert (s["points/d2min_n_jobs"][()] == [1, 1, 2, 1, 1]).all(), s["points/d2min_n_jobs"][()]
assert np.all(np.isfinite(s["points/d2min_ratio"][()])) and st["d2min_n_points"][0] == 5
assert np.ptp(s["points/aging_slope"][()]) == 0.0 and np.isfinite(s["points/aging_slope"][0])
assert st["gamma_c_agree"][0] in (-1, 0, 1) and g[0.2]["gamma_c_agree"] == str(st["gamma_c_agree"][0])
print("  cross-checks: Gamma_C^MSD %.5f, aging slope %.3f, D2min(0*)/D2min(Gamma) %.3f, agree %d" % (
    st["gamma_c_msd"][0], s["points/aging_slope"][0], s["points/d2min_ratio"][0],
    st["gamma_c_agree"][0]))
assert all(r["is_transient_cut"] == "0" for r in rows) and rows[0]["is_boot"] == "0"
assert abs(st["gamma_c"][0] - (0.05 + 0.05 * (2.0 - 1.58) / 0.8)) < 2e-3
assert abs(float(g[0.01]["phi_f"]) - 0.84) < 1e-15 and g[0.01]["is_stationary"] == "1"
assert float(g[0.2]["gamma_nc"]) == st["gamma_nc"][0]
assert all(np.isfinite(s["points/xi"][()])), s["points/xi"][()]
PY

# the plots, where Debian's matplotlib is installed (scripts/install-deps installs it)
if "$py" -c "import matplotlib" 2>/dev/null; then
  expect 0 "" -- "$py" "$here/../../scripts/plot-analysis" --output figs --sweep swout/sweep.h5 job
  n=$(ls figs/*.png 2>/dev/null | wc -l)
  [ "$n" -eq 10 ] && ok || bad "plot-analysis wrote $n PNGs, want 10: $(cat out.txt err.txt)"
  # the sweep's three figures, the Gamma_C cross-checks (sweep format 3) among them
  for f in fig1f-phif fig3a-state fig3e-gammac-checks; do
    [ -s "figs/$f.png" ] && ok || bad "plot-analysis wrote no figs/$f.png: $(cat out.txt err.txt)"
  done
  expect 1 "analyze --job-dir" -- "$py" "$here/../../scripts/plot-analysis" --output figs empty
else
  echo "  (no matplotlib: plot-analysis not tried)"
fi

# bad input
expect 66 "no job directory" -- "$engine" analyze --job-dir nowhere
mkdir -p empty
expect 66 "cannot open" -- "$engine" analyze --job-dir empty
mkdir -p empty/traj
expect 66 "no 'strobe-\*.h5'" -- "$engine" analyze --job-dir empty
cp -r job gap
rm gap/traj/strobe-000020.h5
expect 65 "missing" -- "$engine" analyze --job-dir gap
cp -r job junk
echo "not hdf5" >junk/traj/strobe-000010.h5
expect 65 "not an HDF5 file" -- "$engine" analyze --job-dir junk
[ ! -e gap/analysis.h5.tmp ] && [ ! -e junk/analysis.h5.tmp ] && ok || bad "a refused analysis left a .tmp"
expect 64 "required" -- "$engine" analyze
expect 64 "" -- "$engine" analyze --job-dir job --bogus
expect 64 "unexpected" -- "$engine" analyze --job-dir job extra
expect 64 "non-negative integer" -- "$engine" analyze --job-dir job --msd-every -1
expect 0 "" -- "$engine" analyze --help
grep -q -- "--job-dir" out.txt && ok || bad "analyze --help lacks --job-dir"
expect 66 "run 'demq-engine analyze" -- "$engine" analyze-sweep --output o2 job empty
mkdir -p notan && cp job/traj/strobe-000000.h5 notan/analysis.h5
expect 65 "not an analysis file" -- "$engine" analyze-sweep --output o2 notan
expect 64 "required" -- "$engine" analyze-sweep --output o2
expect 64 "required" -- "$engine" analyze-sweep job
expect 0 "" -- "$engine" analyze-sweep --help
[ ! -e o2 ] || [ -z "$(ls o2)" ] && ok || bad "a refused sweep wrote files"

summary
