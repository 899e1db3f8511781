"""packing_fields_seeds.py - writes the seed inputs of fuzz_packing_fields
(tests/fuzz/corpus/packing_fields/): each a list of the choices fuzz_packing_fields.c decodes,
in its order (the particle count, flags, one choice per root attribute, one per dataset with
the bytes each takes). See what one decodes to with
DEMQ_FUZZ_PRINT=1 build-fuzz/tests/fuzz_packing_fields FILE.
usage: python3 tests/fuzz/packing_fields_seeds.py [DIR]
"""
import os
import sys

ATTRS = ["format", "format_version", "engine_version", "n", "step", "kn", "kt", "gamma_n",
         "gamma_t", "mu", "dt", "protocol", "phi", "pressure", "sigma", "z", "rattler_fraction",
         "n_contacts", "seed", "target_pressure", "pressure_tol", "dphi", "phi_fine",
         "dphi_coarse", "pressure_zero", "phi_start", "relaxation", "damping", "fire_dt_max",
         "fire_alpha_start", "force_tol", "final_force_tol", "ke_tol", "max_relax_steps", "phi_max", "skin",
         "n_compressions", "n_jumps", "n_relaxations", "n_dem_steps", "n_bisections"]
DATASETS = ["box", "id", "type", "radius", "omega", "position", "velocity", "image", "pair",
            "spring"]
NAN, INF, ZERO, NEG, DENORMAL = 0, 2 * 8, 4 * 8, 6 * 8, 7 * 8  # hostile_doubles[] indices x 8


def seed(n=99, flags=0, attrs=None, datasets=None):
    """n: the first byte (< 100: n = 1 + byte); flags: bit 0 protocol none, bit 1 newest
    format; attrs, datasets: name -> the bytes of its choice (default: well-formed)."""
    out = [n] if isinstance(n, int) else list(n)
    out.append(flags)
    for a in ATTRS:
        out += (attrs or {}).get(a, [0])
    for d in DATASETS:
        out += (datasets or {}).get(d, [0, 0])  # choice 0, values as made
    return bytes(out)


SEEDS = {
    # 100 disks, protocol jam: read, set up, sheared and integrated
    "valid-jam": seed(),
    "valid-none-latest": seed(flags=3),
    "valid-fire-chunked": seed(datasets={"position": [8, 8 | 4, 7, 0], "radius": [8, 3, 0]}),
    # the attribute n one more than the rows (integer choice: uint64, n + 1)
    "n-mismatch": seed(attrs={"n": [3, 0, 1, 1]}),
    "position-short": seed(datasets={"position": [3, 0xFF, 0]}),
    "radius-nan": seed(datasets={"radius": [0, 1, 5, 0, NAN]}),
    "radius-negative": seed(datasets={"radius": [0, 1, 7, 0, NEG]}),
    "velocity-inf": seed(datasets={"velocity": [0, 1, 0, 0, INF]}),
    "missing-velocity": seed(datasets={"velocity": [1]}),
    "missing-mu": seed(attrs={"mu": [1]}),
    "format-short": seed(attrs={"format": [4, 2, 0]}),
    "format-vlen": seed(attrs={"format": [6, 0]}),
    "n-double": seed(attrs={"n": [2, 0]}),
    "radius-int": seed(datasets={"radius": [5, 3, 0]}),
    "image-rank3": seed(datasets={"image": [2, 3, 0]}),
    "box-zero": seed(datasets={"box": [0, 3] + [ZERO] * 4}),
    "pair-past-n": seed(datasets={"pair": [0, 1, 1, 0, 1, 0]}),
    # n = 2^20 with every per-disk dataset declared at that size, one compressed chunk written
    "sparse-huge": seed(n=201, datasets={d: [7, 5 + 3 * 8, 0, 63, 0] for d in DATASETS[1:8]}),
    # every value of the positions drawn from the hostile doubles (and a longer input)
    "position-hostile": seed(datasets={"position": [0, 3] + [8 * k for k in range(25)] * 8}),
    # a FIFO no process writes: an external link to it, its raw data, a virtual dataset of it
    "radius-elink-fifo": seed(datasets={"radius": [11, 0, 0]}),
    "radius-external-fifo": seed(datasets={"radius": [12, 0, 0]}),
    "radius-virtual-fifo": seed(datasets={"radius": [13, 1]}),
    # /contacts/pair declared 2^40 x 2 in chunks of 1 row, none written, in the newest format
    # (the harness once wrote that with a fixed-array chunk index of 2^40 entries: 2.7 GB)
    "pair-2e40-latest": seed(flags=3, datasets={"pair": [7, 10, 0, 0]}),
    "n-max-plus-1": seed(n=202),
    "n-zero": seed(n=200),
}

if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__),
                                                             "corpus", "packing_fields")
    os.makedirs(out, exist_ok=True)
    for name, data in SEEDS.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
