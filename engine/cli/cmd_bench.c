/* cmd_bench.c - demq-engine bench: times the force + integrate loop on a configuration (a
 * LAMMPS data file, or a generated dense packing) and prints one JSON object. A benchmark,
 * not a test: it asserts nothing about speed. */
#include <getopt.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "cli.h"
#include "dem.h"

static const char bench_usage[] =
    "usage: demq-engine bench [--input FILE | --n N [--phi PHI] [--seed S]] [--steps K]\n"
    "                         [--warmup W] [--mu MU] [--skin S] [--write-data FILE]\n"
    "                         [--replicate K | KxM] [--threads T] [--kernel K]\n"
    "\n"
    "Times K steps (after W untimed warm-up steps) of the force + integrate loop and prints\n"
    "one JSON object: n, steps, wall_s, ns_per_particle_step, contacts_per_particle,\n"
    "neighbors_per_particle, neighbor_builds, build (compiler and flags), kernel, dt (the time\n"
    "step), the CPU time of the timed steps (cpu_s; below wall_s when the core was shared), the\n"
    "cost split of a further steps/4 timed phase by phase, engine_bytes_per_particle and\n"
    "max_rss_kb.\n"
    "\n"
    "  --input FILE       a packing (.h5, e.g. from 'jam') or a LAMMPS data file\n"
    "  --n N              else: a generated dense packing of N disks (default 5000)\n"
    "  --phi PHI          its packing fraction (default 0.845)\n"
    "  --seed S           its seed (default 1)\n"
    "  --steps K          timed steps (default 20000)\n"
    "  --warmup W         untimed steps first (default 2000)\n"
    "  --mu MU            friction (default 0.1)\n"
    "  --skin S           neighbour-list skin (default 0.3)\n"
    "  --write-data FILE  also write the benchmarked start configuration as a data file\n"
    "  --replicate K      with --input: K x K periodic copies of it (same local structure);\n"
    "                     KxM: K copies along x, M along y (e.g. 5x4: 20 copies)\n"
    "  --threads T        threads (default 1; at most one per 2500 disks; the same bits for\n"
    "                     any T)\n"
    "  --kernel K         contact kernel: auto (default: DEMQ_KERNEL, else the fastest this\n"
    "                     CPU runs), scalar, avx2 or avx512 (the same bits with any)\n"
    "\n"
    "example: taskset -c 0 demq-engine bench --input tests/data/lammps/jam5000.data\n";

struct bench_opts {
    const char *input, *write_data;
    uint64_t n, seed, steps, warmup, rep_x, rep_y;
    double phi, mu, skin;
    int threads;
    int kernel; /* enum dem_kernel */
};

/* "K" (K x K) or "KxM" */
static int parse_replicate(const char *text, uint64_t *kx, uint64_t *ky)
{
    const char *x = strchr(text, 'x');
    if (!x) {
        const int rc = dem_cli_parse_u64("--replicate", text, kx);
        *ky = *kx;
        return rc;
    }
    char head[32];
    const size_t len = (size_t)(x - text);
    if (len == 0 || len >= sizeof head) {
        fprintf(stderr, "demq-engine: --replicate expects K or KxM, got '%s'\n", text);
        return EX_USAGE;
    }
    memcpy(head, text, len);
    head[len] = 0;
    int rc = dem_cli_parse_u64("--replicate", head, kx);
    return rc ? rc : dem_cli_parse_u64("--replicate", x + 1, ky);
}

static int parse(int argc, char **argv, struct bench_opts *o)
{
    static const struct option longopts[] = {{"input", required_argument, 0, 'i'},
                                             {"n", required_argument, 0, 'n'},
                                             {"phi", required_argument, 0, 'p'},
                                             {"seed", required_argument, 0, 'S'},
                                             {"steps", required_argument, 0, 'k'},
                                             {"warmup", required_argument, 0, 'w'},
                                             {"mu", required_argument, 0, 'm'},
                                             {"skin", required_argument, 0, 's'},
                                             {"write-data", required_argument, 0, 'd'},
                                             {"replicate", required_argument, 0, 'r'},
                                             {"threads", required_argument, 0, 'T'},
                                             {"kernel", required_argument, 0, 'K'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    *o = (struct bench_opts){.n = 5000,
                             .seed = 1,
                             .steps = 20000,
                             .warmup = 2000,
                             .rep_x = 1,
                             .rep_y = 1,
                             .phi = 0.845,
                             .mu = 0.1,
                             .skin = 0.3};
    int c, rc = 0, has_n = 0;
    while (!rc && (c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'i':
            o->input = optarg;
            break;
        case 'n':
            rc = dem_cli_parse_u64("--n", optarg, &o->n);
            has_n = 1;
            break;
        case 'p':
            rc = dem_cli_parse_double("--phi", optarg, &o->phi);
            break;
        case 'S':
            rc = dem_cli_parse_u64("--seed", optarg, &o->seed);
            break;
        case 'k':
            rc = dem_cli_parse_u64("--steps", optarg, &o->steps);
            break;
        case 'w':
            rc = dem_cli_parse_u64("--warmup", optarg, &o->warmup);
            break;
        case 'm':
            rc = dem_cli_parse_double("--mu", optarg, &o->mu);
            break;
        case 's':
            rc = dem_cli_parse_double("--skin", optarg, &o->skin);
            break;
        case 'T':
            rc = dem_cli_parse_threads(optarg, &o->threads);
            break;
        case 'd':
            o->write_data = optarg;
            break;
        case 'K':
            o->kernel = dem_contact_kernel_parse(optarg);
            if (o->kernel < 0) {
                fprintf(stderr,
                        "demq-engine bench: --kernel expects auto, scalar, avx2 or avx512, "
                        "got '%s'\n",
                        optarg);
                rc = EX_USAGE;
            } else if (o->kernel != DEM_KERNEL_AUTO &&
                       !dem_contact_kernel_available((enum dem_kernel)o->kernel)) {
                fprintf(stderr,
                        "demq-engine bench: this CPU (or build) cannot run the '%s' "
                        "kernel\n",
                        optarg);
                rc = EX_UNAVAILABLE;
            }
            break;
        case 'r':
            rc = parse_replicate(optarg, &o->rep_x, &o->rep_y);
            break;
        case 'h':
            fputs(bench_usage, stdout);
            return -1;
        default:
            rc = EX_USAGE;
        }
    }
    if (!rc && optind < argc) {
        fprintf(stderr, "demq-engine bench: unexpected argument '%s'\n", argv[optind]);
        rc = EX_USAGE;
    }
    const int copies = o->rep_x * o->rep_y > 1;
    if (!rc && (o->rep_x < 1 || o->rep_x > 100 || o->rep_y < 1 || o->rep_y > 100 ||
                (copies && !o->input))) {
        fprintf(stderr, "demq-engine bench: --replicate K or KxM (1 to 100 each) needs --input\n");
        rc = EX_USAGE;
    }
    if (!rc && o->input && has_n) {
        fprintf(stderr, "demq-engine bench: give --input or --n, not both\n");
        rc = EX_USAGE;
    }
    if (!rc && (o->n < 2 || o->n > 100000000 || !(o->phi > 0.0 && o->phi < 0.95) ||
                !(o->mu >= 0.0) || !(o->skin > 0.0) || o->steps == 0)) {
        fprintf(stderr, "demq-engine bench: need 2 <= n <= 1e8, 0 < phi < 0.95, mu >= 0, "
                        "skin > 0, steps > 0\n");
        rc = EX_DATAERR;
    }
    return rc;
}

/* kx x ky periodic copies of a periodic configuration: the same local structure at kx ky
 * times the size, for a clean O(N) check. Velocities and spins are copied; ids renumbered. */
static int replicate(struct dem_system *s, uint64_t kx, uint64_t ky)
{
    struct dem_system t;
    const size_t n = s->n, m = n * (size_t)(kx * ky);
    int rc = dem_system_init(&t, m);
    if (rc)
        return rc;
    t.law = s->law;
    t.box =
        (struct dem_box){s->box.xlo, s->box.ylo, s->box.lx * (double)kx, s->box.ly * (double)ky};
    size_t c = 0;
    for (uint64_t a = 0; a < kx; a++)
        for (uint64_t b = 0; b < ky; b++)
            for (size_t i = 0; i < n; i++, c++) {
                t.x[c] = s->x[i] + (double)a * s->box.lx;
                t.y[c] = s->y[i] + (double)b * s->box.ly;
                t.vx[c] = s->vx[i];
                t.vy[c] = s->vy[i];
                t.w[c] = s->w[i];
                t.r[c] = s->r[i];
                t.type[c] = s->type[i];
                t.id[c] = (int64_t)c + 1;
            }
    dem_system_release(s);
    *s = t;
    return dem_system_sort_spatial(s);
}

static int load(const struct bench_opts *o, struct dem_system *s)
{
    struct dem_law law;
    dem_law_paper(&law, o->mu);
    if (!o->input) {
        int err = dem_pack_dense(s, o->n, o->phi, o->seed, &law, o->skin);
        if (err)
            fprintf(stderr, "demq-engine bench: cannot make a packing: %s\n", s->errmsg);
        return err ? EX_SOFTWARE : 0;
    }
    struct dem_history hist;
    int rc = dem_cli_read_configuration("bench", o->input, s, &hist);
    if (rc)
        return rc;
    s->law = law;
    const int copies = o->rep_x * o->rep_y > 1;
    if (copies && replicate(s, o->rep_x, o->rep_y)) {
        fprintf(stderr, "demq-engine bench: cannot replicate '%s' %llux%llu times\n", o->input,
                (unsigned long long)o->rep_x, (unsigned long long)o->rep_y);
        dem_history_release(&hist);
        dem_system_release(s);
        return EX_SOFTWARE;
    }
    /* copies lose the springs: the history is kept only for the file as it is */
    int err = dem_system_setup_history(s, o->skin, copies ? NULL : &hist);
    dem_history_release(&hist);
    if (err) {
        fprintf(stderr, "demq-engine bench: '%s': %s\n", o->input, s->errmsg);
        dem_system_release(s);
        return EX_DATAERR;
    }
    return 0;
}

/* Memory the engine holds for the system: per-particle arrays, the list with its history,
 * the cell grid. */
static double engine_bytes(const struct dem_system *s)
{
    const struct dem_neigh *nl = &s->nl;
    /* per particle: 16 arrays of doubles, ids, images, types, flags, the list's row offsets,
     * lengths and column offsets, the cell chain and the 64-byte record of the AVX-512 kernel;
     * per list entry (padding included): partner, touch flag, spring and the three per-entry
     * results; per pair: its column entry */
    const double per_particle = 16 * sizeof(double) + 4 * sizeof(int32_t) + sizeof(int64_t) + 1 +
                                3 * sizeof(size_t) + 3 * sizeof(uint32_t) + 8 * sizeof(double);
    const double per_slot = sizeof(uint32_t) + 1 + 5 * sizeof(double);
    return per_particle * (double)s->n + per_slot * (double)nl->cap_slots +
           sizeof(uint32_t) * (double)nl->n_pairs + sizeof(uint32_t) * (double)nl->cap_cells;
}

/* CPU time of this process (all its threads), user and system. */
static double cpu_s(void)
{
    struct timespec t;
    if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t))
        return 0.0;
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* A shorter run timed phase by phase (the clock calls add a little to each step, so the
 * headline figure comes from the plain loop). */
static int time_phases(struct dem_system *s, uint64_t steps, double out_ns[4])
{
    double t[4] = {0.0, 0.0, 0.0, 0.0};
    for (uint64_t k = 0; k < steps; k++) {
        const double t0 = dem_cli_now_s();
        dem_integrate_first(s);
        const double t1 = dem_cli_now_s();
        int rc = dem_neigh_update(s);
        if (rc)
            return rc;
        const double t2 = dem_cli_now_s();
        dem_contact_forces(s, 1);
        const double t3 = dem_cli_now_s();
        dem_integrate_second(s);
        const double t4 = dem_cli_now_s();
        s->step++;
        t[0] += t1 - t0;
        t[1] += t2 - t1;
        t[2] += t3 - t2;
        t[3] += t4 - t3;
    }
    const double scale = 1e9 / ((double)steps * (double)s->n);
    for (int k = 0; k < 4; k++)
        out_ns[k] = t[k] * scale;
    return DEM_OK;
}

int dem_cmd_bench(int argc, char **argv)
{
    struct bench_opts o;
    int rc = parse(argc, argv, &o);
    if (rc)
        return rc < 0 ? 0 : rc;
    dem_contact_kernel_select((enum dem_kernel)o.kernel);
    struct dem_system s;
    rc = load(&o, &s);
    if (rc)
        return rc;
    s.n_threads = o.threads;
    if (o.write_data && dem_lammps_write(&s, o.write_data)) {
        fprintf(stderr, "demq-engine bench: %s\n", s.errmsg);
        dem_system_release(&s);
        return EX_CANTCREAT;
    }
    int err = dem_system_run(&s, o.warmup);
    const uint64_t builds0 = s.nl.n_builds;
    const double t0 = dem_cli_now_s(), c0 = cpu_s();
    if (!err)
        err = dem_system_run(&s, o.steps);
    const double wall = dem_cli_now_s() - t0, cpu = cpu_s() - c0;
    double split[4] = {0.0, 0.0, 0.0, 0.0};
    if (!err)
        err = time_phases(&s, o.steps / 4 + 1, split);
    if (err) {
        fprintf(stderr, "demq-engine bench: %s\n", dem_strerror(err));
        dem_system_release(&s);
        return EX_SOFTWARE;
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    json_t *out = json_pack(
        "{s:s, s:s, s:I, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:I, s:s, s:s}", "command", "bench",
        "source", o.input ? o.input : "generated", "n", (json_int_t)s.n, "steps",
        (json_int_t)o.steps, "warmup", (json_int_t)o.warmup, "mu", o.mu, "skin", o.skin, "wall_s",
        wall, "ns_per_particle_step", wall * 1e9 / ((double)o.steps * (double)s.n),
        "contacts_per_particle", (double)dem_observe_n_contacts(&s) / (double)s.n,
        "neighbor_builds", (json_int_t)(s.nl.n_builds - builds0), "build", DEMQ_BUILD_FLAGS,
        "kernel", dem_contact_kernel_name(), "version", DEM_VERSION);
    if (out) {
        json_object_set_new(out, "neighbors_per_particle",
                            json_real((double)s.nl.n_pairs / (double)s.n));
        json_object_set_new(out, "threads", json_integer(dem_system_threads(&s)));
        json_object_set_new(out, "cpu_s", json_real(cpu));
        json_object_set_new(out, "ns_per_particle_step_cpu",
                            json_real(cpu * 1e9 / ((double)o.steps * (double)s.n)));
        json_object_set_new(out, "dt", json_real(s.law.dt)); /* demq sweep --dry-run's step */
        json_object_set_new(out, "list_slots_per_particle",
                            json_real((double)s.nl.n_slots / (double)s.n));
        json_object_set_new(out, "split_ns_per_particle_step",
                            json_pack("{s:f, s:f, s:f, s:f}", "first_half_kick_drift", split[0],
                                      "neighbor_check_and_rebuild", split[1], "forces", split[2],
                                      "second_half_kick", split[3]));
        json_object_set_new(out, "engine_bytes_per_particle",
                            json_real(engine_bytes(&s) / (double)s.n));
        json_object_set_new(out, "max_rss_kb", json_integer((json_int_t)ru.ru_maxrss));
    }
    dem_system_release(&s);
    return dem_cli_print_json(out);
}
