/* cmd_run.c - demq-engine run: one whole cyclic-shear job in a job directory (MODEL.md 5).
 *
 * DIR/params.json   the job's parameters, written first (atomically)
 * DIR/packing.h5    the jammed start (made here from the seed, or a copy of --packing)
 * DIR/traj/         stroboscopic frames (strobe-FFFFFF.h5) and high-resolution cycles
 *                   (hires-cCCCCCC.h5), H5MD 1.1, schema/trajectory.md
 * DIR/progress      one JSON object, replaced atomically every few seconds
 * DIR/result.json   written last: the job is finished and the directory is never rewritten
 *
 * The engine knows nothing of the daemon: --progress-fd gives it a descriptor for the same
 * progress records as JSON lines.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "dem.h"
#include "run.h"

#define RUN_EXIT_INTERNAL 1
#define RUN_EXIT_RESUME 75 /* EX_TEMPFAIL: checkpointed, resume me */
#define MAX_CYCLES 10000

static const char run_usage[] =
    "usage: demq-engine run --job-dir DIR --mu MU --gamma G --seed S [options]\n"
    "\n"
    "Runs one quasi-static cyclic-shear job at constant pressure (MODEL.md section 5): jams N\n"
    "disks from the seed (or reads --packing), makes the 4a boundary layers, and shears the\n"
    "cell gamma = 0 -> G -> 0 -> -G -> 0 per cycle at |gammadot| = I sqrt(P), the barostat\n"
    "holding the pressure of the mobile disks at P. Records one stroboscopic frame per cycle\n"
    "(gamma = 0) under DIR/traj/ (H5MD), progress in DIR/progress, and DIR/result.json when\n"
    "done. A finished job directory is never rewritten.\n"
    "\n"
    "  --job-dir DIR          job directory (created if missing; its parent must exist)\n"
    "  --mu MU                friction coefficient (>= 0)\n"
    "  --gamma G              strain amplitude Gamma, in (0, 1]\n"
    "  --seed S               seed of the jammed packing (non-negative integer)\n"
    "  --n N                  number of disks (default 5000; at least about 200 for the layers)\n"
    "  --pressure P           target pressure in units of k_n (default 4e-3)\n"
    "  --inertial-number I    I = gammadot a / sqrt(P / rho) (default 2e-4)\n"
    "  --cycles C             number of cycles (at most 10000)\n"
    "  --strain S             or: accumulated strain 4 G C (default 600; capped at 10000 cycles)\n"
    "  --packing FILE         start from this packing (HDF5 from 'jam', or a LAMMPS data file)\n"
    "  --hires-cycles LIST    cycles also recorded every delta gamma = 0.002, e.g. 10,100-102;\n"
    "                         cycle c is the one from t_w = c to c + 1\n"
    "  --barostat-time T      barostat response time (default sqrt(t_acoustic t_cycle))\n"
    "  --progress-fd FD       also write progress records as JSON lines to descriptor FD\n"
    "  --progress-interval S  seconds between progress records (default 2)\n"
    "  --skin S               neighbour-list skin (default 0.3; results do not depend on it)\n"
    "  --segment-frames F     stroboscopic frames per trajectory file (default: about 2 MiB of\n"
    "                         positions, 512 frames at N = 256, 26 at N = 5000)\n"
    "  --checkpoint-every K   checkpoint every K cycles (default 1), but not sooner than\n"
    "  --checkpoint-min-wall S  S seconds of work after the last one (default 30; 0: every K\n"
    "                         cycles whatever they cost), which keeps checkpoints under 0.1%\n"
    "                         of the run when cycles are short\n"
    "  --checkpoint-wall S    and at least every S seconds of work (default 600)\n"
    "  --exit-after-steps N   checkpoint and exit 75 once the run reaches step N (tests,\n"
    "                         scheduling)\n"
    "  --threads T            threads of the DEM steps, jamming included (default 1; at most\n"
    "                         one per 2500 disks): the same files bit for bit with any T,\n"
    "                         also across a resume; worth it from about 10000 disks\n"
    "\n"
    "Checkpoints (DIR/checkpoints/, the newest two kept) hold the whole state; run again on the\n"
    "same DIR (no other option needed) to resume from the newest valid one, bit for bit as if\n"
    "never stopped. SIGTERM, SIGINT or SIGUSR1: checkpoint at the next step and exit 75.\n"
    "\n"
    "exit status: 0 finished (or already finished), 64 usage, 65 bad parameters or parameters\n"
    "that conflict with the job's params.json, 66 --packing missing, 75 checkpointed (resume\n"
    "me), 1 internal or I/O error (e.g. disk full: the previous checkpoint is intact).\n"
    "\n"
    "example: demq-engine run --job-dir runs/mu0.1-G0.05-s1 --mu 0.1 --gamma 0.05 --seed 1\n";

/* A number; NaN and infinities parse here and are refused by check_params() with status 65
 * (bad parameter), text that is no number at all is a usage error. */
static int parse_real(const char *opt, const char *text, double *out)
{
    char *end;
    *out = strtod(text, &end);
    if (end == text || *end) {
        fprintf(stderr, "demq-engine run: %s expects a number, got '%s'\n", opt, text);
        return EX_USAGE;
    }
    return 0;
}

static int parse_hires(const char *text, struct job_params *p)
{
    size_t cap = 8;
    p->hires = malloc(cap * sizeof *p->hires);
    p->n_hires = 0;
    const char *c = text;
    while (p->hires && *c) {
        char *end;
        errno = 0;
        unsigned long long a = strtoull(c, &end, 10), b;
        if (end == c || *c == '-' || errno)
            goto bad;
        b = a;
        c = end;
        if (*c == '-') {
            c++;
            b = strtoull(c, &end, 10);
            if (end == c || errno || b < a || b - a > MAX_CYCLES)
                goto bad;
            c = end;
        }
        for (unsigned long long v = a; v <= b; v++) {
            if (p->n_hires == cap) {
                uint64_t *h = realloc(p->hires, 2 * cap * sizeof *h);
                if (!h)
                    goto bad;
                p->hires = h;
                cap *= 2;
            }
            p->hires[p->n_hires++] = v;
        }
        if (*c == ',')
            c++;
        else if (*c)
            goto bad;
    }
    /* sort, unique */
    for (size_t i = 1; i < p->n_hires; i++)
        for (size_t j = i; j > 0 && p->hires[j - 1] > p->hires[j]; j--) {
            uint64_t t = p->hires[j];
            p->hires[j] = p->hires[j - 1];
            p->hires[j - 1] = t;
        }
    size_t u = 0;
    for (size_t i = 0; i < p->n_hires; i++)
        if (u == 0 || p->hires[u - 1] != p->hires[i])
            p->hires[u++] = p->hires[i];
    p->n_hires = u;
    return 0;
bad:
    fprintf(stderr,
            "demq-engine run: --hires-cycles expects cycles and ranges like 10,100-102, "
            "got '%s'\n",
            text);
    return EX_USAGE;
}

static int parse(int argc, char **argv, struct run_opts *o)
{
    static const struct option longopts[] = {{"job-dir", required_argument, 0, 'J'},
                                             {"mu", required_argument, 0, 'm'},
                                             {"gamma", required_argument, 0, 'G'},
                                             {"seed", required_argument, 0, 'S'},
                                             {"n", required_argument, 0, 'n'},
                                             {"pressure", required_argument, 0, 'p'},
                                             {"inertial-number", required_argument, 0, 'I'},
                                             {"cycles", required_argument, 0, 'c'},
                                             {"strain", required_argument, 0, 'e'},
                                             {"packing", required_argument, 0, 'P'},
                                             {"hires-cycles", required_argument, 0, 'H'},
                                             {"barostat-time", required_argument, 0, 'b'},
                                             {"progress-fd", required_argument, 0, 'f'},
                                             {"progress-interval", required_argument, 0, 'i'},
                                             {"skin", required_argument, 0, 's'},
                                             {"checkpoint-every", required_argument, 0, 'K'},
                                             {"segment-frames", required_argument, 0, 'F'},
                                             {"checkpoint-wall", required_argument, 0, 'W'},
                                             {"checkpoint-min-wall", required_argument, 0, 'M'},
                                             {"exit-after-steps", required_argument, 0, 'X'},
                                             {"threads", required_argument, 0, 'T'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    o->p = (struct job_params){
        .pressure = 4e-3, .inertial = 2e-4, .strain = 600.0, .skin = 0.3, .n = 5000};
    o->progress_fd = -1;
    o->progress_interval = 2.0;
    o->checkpoint_every = 1;
    o->checkpoint_wall = 600.0;
    o->checkpoint_min_wall = 30.0;
    int c, rc = 0;
    uint64_t fd;
    while (!rc && (c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'J':
            o->job_dir = optarg;
            break;
        case 'm':
            rc = parse_real("--mu", optarg, &o->p.mu);
            o->has_mu = 1;
            break;
        case 'G':
            rc = parse_real("--gamma", optarg, &o->p.gamma);
            o->has_gamma = 1;
            break;
        case 'S':
            rc = cli_parse_u64("--seed", optarg, &o->p.seed);
            o->has_seed = 1;
            break;
        case 'n':
            rc = cli_parse_u64("--n", optarg, &o->p.n);
            o->has_n = 1;
            break;
        case 'p':
            rc = parse_real("--pressure", optarg, &o->p.pressure);
            o->has_pressure = 1;
            break;
        case 'I':
            rc = parse_real("--inertial-number", optarg, &o->p.inertial);
            o->has_inertial = 1;
            break;
        case 'c':
            rc = cli_parse_u64("--cycles", optarg, &o->p.cycles);
            o->has_cycles = 1;
            break;
        case 'e':
            rc = parse_real("--strain", optarg, &o->p.strain);
            o->has_strain = 1;
            break;
        case 'P':
            if (snprintf(o->p.packing, sizeof o->p.packing, "%s", optarg) >=
                (int)sizeof o->p.packing) {
                fprintf(stderr, "demq-engine run: --packing path too long\n");
                rc = EX_USAGE;
            }
            o->has_packing = 1;
            break;
        case 'H':
            free(o->p.hires);
            rc = parse_hires(optarg, &o->p);
            o->has_hires = 1;
            break;
        case 'b':
            rc = parse_real("--barostat-time", optarg, &o->p.barostat_time);
            o->has_barostat = 1;
            break;
        case 'f':
            rc = cli_parse_u64("--progress-fd", optarg, &fd);
            if (!rc && (fd > 1024 || fcntl((int)fd, F_GETFD) < 0)) {
                fprintf(stderr, "demq-engine run: --progress-fd %llu is not an open descriptor\n",
                        (unsigned long long)fd);
                rc = EX_USAGE;
            }
            o->progress_fd = (int)fd;
            break;
        case 'i':
            rc = cli_parse_double("--progress-interval", optarg, &o->progress_interval);
            if (!rc && !(o->progress_interval > 0.0)) {
                fprintf(stderr, "demq-engine run: --progress-interval must be > 0\n");
                rc = EX_USAGE;
            }
            break;
        case 's':
            rc = cli_parse_double("--skin", optarg, &o->p.skin);
            break;
        case 'K':
            rc = cli_parse_u64("--checkpoint-every", optarg, &o->checkpoint_every);
            if (!rc && o->checkpoint_every == 0) {
                fprintf(stderr, "demq-engine run: --checkpoint-every must be at least 1\n");
                rc = EX_USAGE;
            }
            break;
        case 'W':
            rc = cli_parse_double("--checkpoint-wall", optarg, &o->checkpoint_wall);
            if (!rc && !(o->checkpoint_wall > 0.0)) {
                fprintf(stderr, "demq-engine run: --checkpoint-wall must be > 0\n");
                rc = EX_USAGE;
            }
            break;
        case 'M':
            rc = cli_parse_double("--checkpoint-min-wall", optarg, &o->checkpoint_min_wall);
            if (!rc && !(o->checkpoint_min_wall >= 0.0)) {
                fprintf(stderr, "demq-engine run: --checkpoint-min-wall must be >= 0\n");
                rc = EX_USAGE;
            }
            break;
        case 'X':
            rc = cli_parse_u64("--exit-after-steps", optarg, &o->exit_after_steps);
            break;
        case 'T':
            rc = cli_parse_threads(optarg, &o->threads);
            break;
        case 'F':
            rc = cli_parse_u64("--segment-frames", optarg, &o->p.segment_frames);
            o->has_segment_frames = 1;
            break;
        case 'h':
            fputs(run_usage, stdout);
            return -1;
        default:
            rc = EX_USAGE;
        }
    }
    if (!rc && optind < argc) {
        fprintf(stderr, "demq-engine run: unexpected argument '%s'\n", argv[optind]);
        rc = EX_USAGE;
    }
    if (!rc && !o->job_dir) {
        fprintf(stderr, "demq-engine run: --job-dir is required; see 'demq-engine run --help'\n");
        rc = EX_USAGE;
    }
    if (!rc && o->has_cycles && o->has_strain) {
        fprintf(stderr, "demq-engine run: give --cycles or --strain, not both\n");
        rc = EX_USAGE;
    }
    return rc;
}

/* ---- params.json -------------------------------------------------------------------- */

static json_t *params_json(const struct job_params *p)
{
    json_t *h = json_array();
    for (size_t k = 0; h && k < p->n_hires; k++)
        json_array_append_new(h, json_integer((json_int_t)p->hires[k]));
    json_t *o = json_pack("{s:s, s:i, s:s, s:f, s:f, s:I, s:I, s:f, s:f, s:I, s:o, s:f, s:f, s:o}",
                          "format", "demq-job", "format_version", 1, "engine_version", DEM_VERSION,
                          "mu", p->mu, "gamma", p->gamma, "seed", (json_int_t)p->seed, "n",
                          (json_int_t)p->n, "pressure", p->pressure, "inertial_number", p->inertial,
                          "cycles", (json_int_t)p->cycles, "hires_cycles", h, "barostat_time",
                          p->barostat_time, "skin", p->skin, "packing",
                          p->packing[0] ? json_string(p->packing) : json_null());
    if (o && p->has_strain)
        json_object_set_new(o, "strain", json_real(p->strain));
    if (o)
        json_object_set_new(o, "segment_frames", json_integer((json_int_t)p->segment_frames));
    return o;
}

/* Writes a JSON object to path atomically (tmp, fsync, rename, fsync the directory). */
static int write_json_file(const char *path, json_t *obj, int durable)
{
    char tmp[4200], msg[512];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *fp = fopen(tmp, "w");
    if (!fp) {
        fprintf(stderr, "demq-engine run: cannot write '%s': %s\n", tmp, strerror(errno));
        return RUN_EXIT_INTERNAL;
    }
    int bad = json_dumpf(obj, fp, JSON_INDENT(2) | JSON_REAL_PRECISION(17) | JSON_SORT_KEYS) != 0 ||
              fputc('\n', fp) == EOF;
    if (!durable) {
        bad |= fclose(fp) != 0;
        if (!bad && rename(tmp, path) != 0)
            bad = 1;
        if (bad) {
            fprintf(stderr, "demq-engine run: cannot write '%s': %s\n", path, strerror(errno));
            remove(tmp);
            return RUN_EXIT_INTERNAL;
        }
        return 0;
    }
    if (bad) {
        fclose(fp);
        remove(tmp);
        fprintf(stderr, "demq-engine run: cannot write '%s': %s\n", tmp, strerror(errno));
        return RUN_EXIT_INTERNAL;
    }
    if (dem_file_commit(fp, tmp, path, msg, sizeof msg)) {
        fprintf(stderr, "demq-engine run: %s\n", msg);
        return RUN_EXIT_INTERNAL;
    }
    return 0;
}

/* Fills the options the command line did not give from params.json; refuses (65) the ones
 * that conflict with it. */
static int merge_params(const char *path, struct run_opts *o)
{
    json_error_t jerr;
    json_t *j = json_load_file(path, 0, &jerr);
    if (!j || !json_is_object(j)) {
        fprintf(stderr, "demq-engine run: '%s' is not a job parameter file: %s (line %d)\n", path,
                jerr.text, jerr.line);
        json_decref(j);
        return EX_DATAERR;
    }
    struct job_params *p = &o->p;
    int rc = 0;
#define MERGE_REAL(key, field, given)                                                              \
    do {                                                                                           \
        json_t *v = json_object_get(j, key);                                                       \
        if (!json_is_number(v)) {                                                                  \
            fprintf(stderr, "demq-engine run: '%s' has no number '%s'\n", path, key);              \
            rc = EX_DATAERR;                                                                       \
        } else if (given && json_number_value(v) != p->field) {                                    \
            fprintf(stderr,                                                                        \
                    "demq-engine run: --%s %.17g conflicts with the job's %s = %.17g in '%s'\n",   \
                    key, (double)p->field, key, json_number_value(v), path);                       \
            rc = EX_DATAERR;                                                                       \
        } else {                                                                                   \
            p->field = json_number_value(v);                                                       \
        }                                                                                          \
    } while (0)
#define MERGE_INT(key, field, given)                                                               \
    do {                                                                                           \
        json_t *v = json_object_get(j, key);                                                       \
        if (!json_is_integer(v) || json_integer_value(v) < 0) {                                    \
            fprintf(stderr, "demq-engine run: '%s' has no count '%s'\n", path, key);               \
            rc = EX_DATAERR;                                                                       \
        } else if (given && (uint64_t)json_integer_value(v) != p->field) {                         \
            fprintf(                                                                               \
                stderr, "demq-engine run: --%s %llu conflicts with the job's %s = %lld in '%s'\n", \
                key, (unsigned long long)p->field, key, (long long)json_integer_value(v), path);   \
            rc = EX_DATAERR;                                                                       \
        } else {                                                                                   \
            p->field = (uint64_t)json_integer_value(v);                                            \
        }                                                                                          \
    } while (0)
    MERGE_REAL("mu", mu, o->has_mu);
    MERGE_REAL("gamma", gamma, o->has_gamma);
    MERGE_INT("seed", seed, o->has_seed);
    MERGE_INT("n", n, o->has_n);
    MERGE_REAL("pressure", pressure, o->has_pressure);
    MERGE_REAL("inertial_number", inertial, o->has_inertial);
    MERGE_INT("cycles", cycles, o->has_cycles);
    MERGE_REAL("barostat_time", barostat_time, o->has_barostat);
    MERGE_REAL("skin", skin, 0);
    MERGE_INT("segment_frames", segment_frames, o->has_segment_frames);
#undef MERGE_REAL
#undef MERGE_INT
    json_t *st = json_object_get(j, "strain");
    if (!rc && o->has_strain && (!json_is_number(st) || json_number_value(st) != p->strain)) {
        fprintf(stderr, "demq-engine run: --strain %g conflicts with the job in '%s'\n", p->strain,
                path);
        rc = EX_DATAERR;
    }
    p->has_strain = json_is_number(st);
    if (p->has_strain)
        p->strain = json_number_value(st);
    json_t *pk = json_object_get(j, "packing");
    const char *pks = json_is_string(pk) ? json_string_value(pk) : "";
    if (!rc && o->has_packing && strcmp(pks, p->packing) != 0) {
        fprintf(stderr, "demq-engine run: --packing '%s' conflicts with the job's '%s' in '%s'\n",
                p->packing, pks, path);
        rc = EX_DATAERR;
    }
    snprintf(p->packing, sizeof p->packing, "%s", pks);
    json_t *h = json_object_get(j, "hires_cycles");
    size_t nh = json_is_array(h) ? json_array_size(h) : 0;
    int same = o->has_hires ? nh == p->n_hires : 1;
    uint64_t *hires = malloc((nh + 1) * sizeof *hires);
    for (size_t k = 0; hires && k < nh; k++) {
        json_t *v = json_array_get(h, k);
        hires[k] = json_is_integer(v) ? (uint64_t)json_integer_value(v) : 0;
        if (o->has_hires && same && hires[k] != p->hires[k])
            same = 0;
    }
    if (!rc && !same) {
        fprintf(stderr, "demq-engine run: --hires-cycles conflicts with the job in '%s'\n", path);
        rc = EX_DATAERR;
    }
    free(p->hires);
    p->hires = hires;
    p->n_hires = nh;
    json_decref(j);
    return rc;
}

/* Parameter checks (65) that do not need the packing. */
static int check_params(struct run_opts *o)
{
    struct job_params *p = &o->p;
    char msg[256];
    struct dem_shear_params sp;
    dem_shear_defaults(&sp);
    sp.gamma_amp = p->gamma;
    sp.pressure = p->pressure;
    sp.inertial = p->inertial;
    sp.barostat_time = p->barostat_time;
    if (!(p->mu >= 0.0) || !isfinite(p->mu)) {
        fprintf(stderr, "demq-engine run: friction mu must be >= 0, got %g\n", p->mu);
        return EX_DATAERR;
    }
    if (dem_shear_check(&sp, msg, sizeof msg)) {
        fprintf(stderr, "demq-engine run: %s\n", msg);
        return EX_DATAERR;
    }
    if (!(p->skin > 0.0)) {
        fprintf(stderr, "demq-engine run: --skin must be > 0, got %g\n", p->skin);
        return EX_USAGE;
    }
    /* the cell must hold the boundary layers: L - 2 (4a) >= 4 R_L at phi about 0.84 (the
     * exact test is made on the packing) */
    const double disk = 0.5 * DEM_PI * (1.0 + 1.4 * 1.4), need = 2.0 * 4.0 + 4.0 * 1.4;
    const double side = sqrt((double)p->n * disk / 0.84);
    if (p->n < 2 || side < need) {
        fprintf(stderr,
                "demq-engine run: --n %llu disks make a cell of side about %.3g: too small for "
                "boundary layers of 4a (the side must exceed %.3g: N >= %.0f)\n",
                (unsigned long long)p->n, side, need, ceil(need * need * 0.84 / disk));
        return EX_DATAERR;
    }
    if (p->n > UINT32_MAX) {
        fprintf(stderr, "demq-engine run: --n %llu is too many disks\n", (unsigned long long)p->n);
        return EX_DATAERR;
    }
    if (!p->cycles) {
        if (!(p->strain > 0.0)) {
            fprintf(stderr, "demq-engine run: --strain must be > 0, got %g\n", p->strain);
            return EX_DATAERR;
        }
        double c = ceil(p->strain / (4.0 * p->gamma) - 1e-9);
        if (c > MAX_CYCLES) {
            fprintf(stderr,
                    "demq-engine run: strain %g at Gamma = %g is %.0f cycles: capped at %d\n",
                    p->strain, p->gamma, c, MAX_CYCLES);
            c = MAX_CYCLES;
        }
        p->cycles = c < 1.0 ? 1 : (uint64_t)c;
    }
    if (p->cycles > MAX_CYCLES) {
        fprintf(stderr, "demq-engine run: --cycles %llu is more than the cap of %d\n",
                (unsigned long long)p->cycles, MAX_CYCLES);
        return EX_DATAERR;
    }
    for (size_t k = 0; k < p->n_hires; k++)
        if (p->hires[k] >= p->cycles) {
            fprintf(stderr,
                    "demq-engine run: hires cycle %llu is not in the run (cycles 0 to %llu)\n",
                    (unsigned long long)p->hires[k], (unsigned long long)p->cycles - 1);
            return EX_DATAERR;
        }
    return 0;
}

/* ---- progress ----------------------------------------------------------------------- */

struct progress {
    const char *path;
    int fd;
    double interval, t_last, t_start;
    uint64_t step_last;
};

static void progress_emit(struct progress *pr, const char *state, json_t *extra)
{
    json_t *o = extra ? extra : json_object();
    json_object_set_new(o, "state", json_string(state));
    json_object_set_new(o, "unix_time", json_real((double)time(NULL)));
    char *line = json_dumps(o, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(10));
    if (line) {
        if (pr->fd >= 0) {
            size_t len = strlen(line), off = 0;
            line[len] = '\n';
            while (off < len + 1) {
                ssize_t w = write(pr->fd, line + off, len + 1 - off);
                if (w < 0 && errno == EINTR)
                    continue;
                if (w <= 0) {
                    pr->fd = -1; /* the reader went away: the run goes on */
                    break;
                }
                off += (size_t)w;
            }
            line[len] = '\0';
        }
        free(line);
    }
    write_json_file(pr->path, o, 0);
    json_decref(o);
}

/* ---- the run ------------------------------------------------------------------------ */

static int copy_file(const char *from, const char *to)
{
    char tmp[4200], msg[512];
    snprintf(tmp, sizeof tmp, "%s.tmp", to);
    FILE *in = fopen(from, "rb");
    if (!in) {
        fprintf(stderr, "demq-engine run: cannot open packing '%s': %s\n", from, strerror(errno));
        return EX_NOINPUT;
    }
    FILE *out = fopen(tmp, "wb");
    if (!out) {
        fprintf(stderr, "demq-engine run: cannot write '%s': %s\n", tmp, strerror(errno));
        fclose(in);
        return RUN_EXIT_INTERNAL;
    }
    char buf[65536];
    size_t got;
    int bad = 0;
    while ((got = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, got, out) != got)
            bad = 1;
    bad |= ferror(in);
    fclose(in);
    if (bad) {
        fclose(out);
        remove(tmp);
        fprintf(stderr, "demq-engine run: cannot copy '%s' to '%s'\n", from, to);
        return RUN_EXIT_INTERNAL;
    }
    if (dem_file_commit(out, tmp, to, msg, sizeof msg)) {
        fprintf(stderr, "demq-engine run: %s\n", msg);
        return RUN_EXIT_INTERNAL;
    }
    return 0;
}

static int make_dir(const char *path)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return 0;
        errno = ENOTDIR;
    }
    fprintf(stderr, "demq-engine run: cannot make directory '%s': %s\n", path, strerror(errno));
    return RUN_EXIT_INTERNAL;
}

/* Removes trajectory files the run does not (yet) have: stroboscopic segments whose first
 * frame is >= first_frame, high-resolution cycles >= cycle, and any .tmp (an unfinished
 * write). Only our own names are touched. */
static int clean_traj(const char *traj, uint64_t first_frame, uint64_t cycle)
{
    DIR *d = opendir(traj);
    if (!d)
        return errno == ENOENT ? 0 : -1;
    struct dirent *e;
    char path[4400];
    int rc = 0;
    while ((e = readdir(d)) != NULL) {
        const char *nm = e->d_name;
        const size_t len = strlen(nm);
        unsigned long long v;
        int go;
        if (strncmp(nm, "strobe-", 7) == 0)
            go = (len > 4 && strcmp(nm + len - 4, ".tmp") == 0) ||
                 sscanf(nm + 7, "%llu", &v) != 1 || v >= first_frame;
        else if (strncmp(nm, "hires-c", 7) == 0)
            go = (len > 4 && strcmp(nm + len - 4, ".tmp") == 0) ||
                 sscanf(nm + 7, "%llu", &v) != 1 || v >= cycle;
        else
            continue;
        if (!go)
            continue;
        snprintf(path, sizeof path, "%s/%s", traj, nm);
        if (unlink(path) != 0)
            rc = -1;
    }
    closedir(d);
    return rc;
}

static const char *jpath(struct run *r, const char *name)
{
    snprintf(r->path, sizeof r->path, "%s/%s", r->dir, name);
    return r->path;
}

static double unwrapped_x(const struct dem_system *s, size_t i)
{
    return s->x[i] + (double)s->ix[i] * s->box.lx;
}

/* The observables of the current state as a frame. */
static int frame_of(struct run *r, struct dem_frame *f, double dx2)
{
    struct dem_coordination c;
    int rc = dem_shear_coordination(&r->sh, &r->s, &c);
    if (rc)
        return rc;
    *f = (struct dem_frame){.step = r->s.step,
                            .cycle = r->sh.cycle,
                            .time = (double)r->s.step * r->s.law.dt,
                            .gamma = r->sh.gamma,
                            .L = r->sh.L,
                            .H = r->sh.H,
                            .phi = dem_shear_phi(&r->sh),
                            .pressure = r->sh.p_mobile,
                            .pressure_mean =
                                r->p_count ? r->p_sum / (double)r->p_count : r->sh.p_mobile,
                            .sigma_xy = r->sh.sxy_mobile,
                            .z = c.z,
                            .rattler_fraction = c.rattler_fraction,
                            .dx2 = dx2};
    return DEM_OK;
}

/* Dx2(1) of the mobile disks since the last stroboscopic frame; remembers this one. */
static double one_cycle_dx2(struct run *r)
{
    double sum = 0.0;
    size_t count = 0;
    for (size_t i = 0; i < r->s.n; i++) {
        const double x = unwrapped_x(&r->s, i);
        if (!r->s.is_driven[i]) {
            const double d = x - r->prev_x[i];
            sum += d * d;
            count++;
        }
        r->prev_x[i] = x;
    }
    return count ? sum / (double)count : 0.0;
}

static int traj_fail(struct dem_traj *t)
{
    fprintf(stderr, "demq-engine run: trajectory: %s\n", t->errmsg);
    return RUN_EXIT_INTERNAL;
}

/* Steps k into a high-resolution cycle that are recorded: every hires_stride steps (delta
 * gamma = 0.002) and the turning points. */
static int hires_due(const struct run *r, uint64_t k)
{
    const uint64_t q = r->sh.n_quarter;
    return k % r->hires_stride == 0 || k % q == 0;
}

static int hires_frame(struct run *r)
{
    struct dem_frame f;
    if (frame_of(r, &f, NAN))
        return RUN_EXIT_INTERNAL;
    return dem_traj_add(&r->hires, &r->s, &f) ? traj_fail(&r->hires) : 0;
}

int run_open_hires(struct run *r)
{
    char name[64], traj[2200];
    snprintf(name, sizeof name, "hires-c%06llu", (unsigned long long)r->sh.cycle);
    snprintf(traj, sizeof traj, "%s/traj", r->dir);
    if (dem_traj_open(&r->hires, traj, name, &r->s, 0))
        return traj_fail(&r->hires);
    r->hires.n_params = r->strobe.n_params;
    r->hires.param_names = r->strobe.param_names;
    r->hires.param_values = r->strobe.param_values;
    r->hires_open = 1;
    return 0;
}

static int hires_begin(struct run *r)
{
    int rc = run_open_hires(r);
    return rc ? rc : hires_frame(r);
}

static json_t *progress_record(struct run *r, double rate)
{
    const struct job_params *p = &r->o->p;
    const uint64_t per_cycle = 4 * r->sh.n_quarter;
    const double left = (double)(p->cycles - r->sh.cycle) * (double)per_cycle - (double)r->sh.k;
    return json_pack("{s:I, s:I, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:f}", "cycle",
                     (json_int_t)r->sh.cycle, "cycles", (json_int_t)p->cycles, "step",
                     (json_int_t)r->s.step, "steps_total", (json_int_t)(p->cycles * per_cycle),
                     "gamma", r->sh.gamma, "phi", dem_shear_phi(&r->sh), "pressure", r->sh.p_mobile,
                     "H", r->sh.H, "steps_per_s", rate, "eta_s", rate > 0.0 ? left / rate : -1.0);
}

/* Reads the packing into r->s and r->hist. */
static int load_packing(struct run *r, const char *path)
{
    int rc = cli_read_configuration("run", path, &r->s, &r->hist);
    if (rc)
        return rc;
    if (r->o->has_n && r->s.n != r->o->p.n) {
        fprintf(stderr, "demq-engine run: --n %llu but the packing '%s' has %zu disks\n",
                (unsigned long long)r->o->p.n, path, r->s.n);
        return EX_DATAERR;
    }
    r->o->p.n = r->s.n;
    return 0;
}

/* The number of disks of --packing, before anything is written (params.json holds it). */
static int peek_packing_size(struct run_opts *o)
{
    struct dem_system s;
    struct dem_history h;
    memset(&s, 0, sizeof s);
    int rc = cli_read_configuration("run", o->p.packing, &s, &h);
    if (rc)
        return rc;
    if (o->has_n && s.n != o->p.n) {
        fprintf(stderr, "demq-engine run: --n %llu but the packing '%s' has %zu disks\n",
                (unsigned long long)o->p.n, o->p.packing, s.n);
        rc = EX_DATAERR;
    }
    o->p.n = s.n;
    o->has_n = 1;
    dem_history_release(&h);
    dem_system_release(&s);
    return rc;
}

/* The jammed start: DIR/packing.h5 (or .data), made or copied once and then always read. */
static int prepare_packing(struct run *r, char *used, size_t size)
{
    struct job_params *p = &r->o->p;
    struct stat st;
    if (p->packing[0]) {
        int is_h5 = dem_file_is_hdf5(p->packing);
        if (is_h5 < 0) {
            fprintf(stderr, "demq-engine run: cannot open packing '%s': %s\n", p->packing,
                    strerror(errno));
            return EX_NOINPUT;
        }
        snprintf(used, size, "%s/%s", r->dir, is_h5 ? "packing.h5" : "packing.data");
        if (stat(used, &st) != 0) {
            int rc = copy_file(p->packing, used);
            if (rc)
                return rc;
        }
        return load_packing(r, used);
    }
    snprintf(used, size, "%s/packing.h5", r->dir);
    if (stat(used, &st) == 0)
        return load_packing(r, used);
    struct dem_jam_params jp;
    dem_jam_defaults(&jp);
    jp.threads = r->o->threads;
    jp.n = (size_t)p->n;
    jp.mu = p->mu;
    jp.seed = p->seed;
    jp.pressure = p->pressure;
    jp.skin = p->skin;
    char msg[256];
    if (dem_jam_check(&jp, msg, sizeof msg)) {
        fprintf(stderr, "demq-engine run: %s\n", msg);
        return EX_DATAERR;
    }
    struct dem_system js;
    struct dem_jam_result jr;
    int err = dem_jam(&jp, &js, &jr);
    if (err) {
        fprintf(stderr, "demq-engine run: jamming: %s\n", js.errmsg);
        return err == DEM_EINVAL ? EX_DATAERR : RUN_EXIT_INTERNAL;
    }
    struct dem_packing_info info = {.has_jam = 1, .jam = jp, .result = jr, .law = js.law};
    err = dem_packing_write(&js, used, &info);
    if (err)
        fprintf(stderr, "demq-engine run: %s\n", js.errmsg);
    dem_system_release(&js);
    return err ? RUN_EXIT_INTERNAL : load_packing(r, used);
}

int run_open_traj(struct run *r)
{
    const struct job_params *p = &r->o->p;
    char traj[2200];
    snprintf(traj, sizeof traj, "%s/traj", r->dir);
    if (make_dir(traj))
        return RUN_EXIT_INTERNAL;
    /* segments of about 2 MiB of positions: a bounded number of frames waits in memory (and
     * in each checkpoint); a function of N only, so a resumed run cuts the same segments */
    size_t per_segment = (size_t)(2u << 20) / (16 * r->s.n);
    per_segment = per_segment < 1 ? 1 : (per_segment > 1000 ? 1000 : per_segment);
    if (p->segment_frames)
        per_segment = (size_t)p->segment_frames;
    if (dem_traj_open(&r->strobe, traj, "strobe", &r->s, per_segment))
        return traj_fail(&r->strobe);
    const char *names[] = {
        "mu",         "gamma", "seed", "n",         "pressure", "inertial_number", "cycles",
        "L",          "H0",    "dt",   "n_quarter", "dgamma",   "barostat_time",   "layer",
        "n_boundary", "xc",    "yc"};
    const double values[] = {p->mu,       p->gamma,      (double)p->seed,          (double)p->n,
                             p->pressure, p->inertial,   (double)p->cycles,        r->sh.L,
                             r->sh.H0,    r->s.law.dt,   (double)r->sh.n_quarter,  r->sh.dgamma,
                             r->sh.tau_p, r->sh.p.layer, (double)r->sh.n_boundary, r->sh.xc,
                             r->sh.yc};
    const size_t np = sizeof values / sizeof values[0];
    for (size_t k = 0; k < np; k++) {
        r->param_names[k] = names[k];
        r->param_values[k] = values[k];
    }
    r->strobe.n_params = np;
    r->strobe.param_names = r->param_names;
    r->strobe.param_values = r->param_values;
    return 0;
}

/* A fresh start: the packing, the cell, frame 0. */
static int start_fresh(struct run *r)
{
    struct job_params *p = &r->o->p;
    char packing[2200];
    int rc = prepare_packing(r, packing, sizeof packing);
    if (rc)
        return rc;
    struct dem_shear_params sp;
    dem_shear_defaults(&sp);
    sp.gamma_amp = p->gamma;
    sp.pressure = p->pressure;
    sp.inertial = p->inertial;
    sp.barostat_time = p->barostat_time;
    dem_law_paper(&r->s.law, p->mu);
    int err = dem_shear_prepare(&r->sh, &r->s, &sp);
    if (!err)
        err = dem_system_setup_history(&r->s, p->skin, &r->hist);
    if (!err)
        err = dem_shear_start(&r->sh, &r->s);
    if (err) {
        fprintf(stderr, "demq-engine run: %s\n", r->s.errmsg);
        return err == DEM_EINVAL || err == DEM_EFORMAT ? EX_DATAERR : RUN_EXIT_INTERNAL;
    }
    r->hires_stride = (uint64_t)llround(0.002 / r->sh.dgamma);
    if (r->hires_stride < 1)
        r->hires_stride = 1;
    char traj[2200];
    snprintf(traj, sizeof traj, "%s/traj", r->dir);
    if (clean_traj(traj, UINT64_MAX, UINT64_MAX)) {
        fprintf(stderr, "demq-engine run: cannot clean '%s': %s\n", traj, strerror(errno));
        return RUN_EXIT_INTERNAL;
    }
    rc = run_open_traj(r);
    if (rc)
        return rc;
    r->prev_x = malloc((r->s.n + 1) * sizeof *r->prev_x);
    if (!r->prev_x) {
        fprintf(stderr, "demq-engine run: out of memory\n");
        return RUN_EXIT_INTERNAL;
    }
    for (size_t i = 0; i < r->s.n; i++)
        r->prev_x[i] = unwrapped_x(&r->s, i);
    struct dem_frame f;
    if (frame_of(r, &f, NAN) || dem_traj_add(&r->strobe, &r->s, &f))
        return traj_fail(&r->strobe);
    return 0;
}

/* Signals: SIGTERM, SIGINT and SIGUSR1 ask for a checkpoint at the next step and exit 75.
 * Before the shear loop (jamming, loading) there is nothing to save: exit 75 at once (every
 * file is written atomically, so nothing is half-done). */
static volatile sig_atomic_t stop_requested, in_loop;

static void on_stop(int sig)
{
    (void)sig;
    if (!in_loop)
        _exit(RUN_EXIT_RESUME);
    stop_requested = 1;
}

static void install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGUSR1, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
}

static int checkpoint(struct run *r)
{
    const double t0 = cli_now_s();
    if (ckpt_write(r))
        return RUN_EXIT_INTERNAL;
    r->t_checkpoint = cli_now_s();
    r->checkpoint_s += r->t_checkpoint - t0;
    return 0;
}

static int run_job(struct run *r)
{
    struct run_opts *o = r->o;
    struct job_params *p = &o->p;
    struct progress pr = {.path = NULL, .fd = o->progress_fd, .interval = o->progress_interval};
    char progress_path[2200];
    snprintf(progress_path, sizeof progress_path, "%s/progress", r->dir);
    pr.path = progress_path;
    r->wall_start = cli_now_s();
    progress_emit(&pr, "starting", NULL);

    int rc = ckpt_resume(r);
    if (rc == 1) {
        char traj[2200];
        snprintf(traj, sizeof traj, "%s/traj", r->dir);
        /* the trajectory as the checkpoint knows it: later segments and hires cycles go */
        if (clean_traj(traj, r->strobe.n_committed, r->sh.cycle)) {
            fprintf(stderr, "demq-engine run: cannot clean '%s': %s\n", traj, strerror(errno));
            return RUN_EXIT_INTERNAL;
        }
        rc = 0;
    } else if (rc == 0) {
        if (r->resumable)
            fprintf(stderr,
                    "demq-engine run: job '%s' has no usable checkpoint: starting it "
                    "over\n",
                    r->dir);
        rc = start_fresh(r);
        if (!rc)
            rc = checkpoint(r); /* the start itself: a crash now resumes without re-jamming */
    } else {
        rc = RUN_EXIT_INTERNAL;
    }
    if (rc)
        return rc;

    const uint64_t q = r->sh.n_quarter;
    const double t_loop = cli_now_s();
    const uint64_t step_loop = r->s.step;
    double t_last = t_loop;
    uint64_t step_last = r->s.step;
    double rate = 0.0;
    struct dem_frame f;
    memset(&f, 0, sizeof f);
    r->t_checkpoint = t_loop;
    /* the cost split of result.json: the steps (of which neighbour list and forces, timed in
     * dem_system_forces) and everything else in the loop (frames, checkpoints, progress) */
    double t_steps = 0.0;
    r->s.timing.on = 1;
    r->s.n_threads = o->threads;
    r->s.timing.neigh_s = r->s.timing.forces_s = 0.0;
    in_loop = 1;
    progress_emit(&pr, "running", progress_record(r, rate));
    while (r->sh.cycle < p->cycles) {
        if (stop_requested || (o->exit_after_steps && r->s.step >= o->exit_after_steps)) {
            rc = checkpoint(r);
            if (!rc) {
                progress_emit(&pr, "checkpointed", progress_record(r, rate));
                fprintf(stderr,
                        "demq-engine run: checkpointed at cycle %llu, step %llu; "
                        "exit %d (resume me)\n",
                        (unsigned long long)r->sh.cycle, (unsigned long long)r->s.step,
                        RUN_EXIT_RESUME);
            }
            return rc ? rc : RUN_EXIT_RESUME;
        }
        if (r->sh.k == 0 && r->hires_next < p->n_hires && p->hires[r->hires_next] == r->sh.cycle &&
            !r->hires_open) {
            rc = hires_begin(r);
            if (rc)
                return rc;
        }
        const double t_step0 = cli_now_s();
        int done = dem_shear_step(&r->sh, &r->s);
        t_steps += cli_now_s() - t_step0;
        if (done < 0) {
            fprintf(stderr, "demq-engine run: %s\n", r->s.errmsg);
            return RUN_EXIT_INTERNAL;
        }
        r->p_sum += r->sh.p_mobile;
        r->p_count++;
        if (r->hires_open && (done || hires_due(r, r->sh.k))) {
            rc = hires_frame(r);
            if (rc)
                return rc;
            if (done) {
                if (dem_traj_flush(&r->hires))
                    return traj_fail(&r->hires);
                dem_traj_release(&r->hires);
                r->hires_open = 0;
                r->hires_next++;
            }
        }
        int want_checkpoint = 0;
        if (done) {
            const int esc = dem_shear_escaped(&r->sh, &r->s);
            if (esc >= 0) {
                fprintf(stderr,
                        "demq-engine run: mobile disk %d left the cell at cycle %llu (the "
                        "boundary layers opened; Gamma = %g is too large for them)\n",
                        esc, (unsigned long long)r->sh.cycle, p->gamma);
                return RUN_EXIT_INTERNAL;
            }
            if (frame_of(r, &f, one_cycle_dx2(r)) || dem_traj_add(&r->strobe, &r->s, &f))
                return traj_fail(&r->strobe);
            r->last_p_mean = f.pressure_mean;
            r->p_sum = 0.0;
            r->p_count = 0;
            want_checkpoint = r->sh.cycle % o->checkpoint_every == 0 && r->sh.cycle < p->cycles &&
                              cli_now_s() - r->t_checkpoint >= o->checkpoint_min_wall;
        }
        if ((r->s.step & 1023) == 0 || done) {
            const double now = cli_now_s();
            if (now - t_last >= pr.interval) {
                rate = (double)(r->s.step - step_last) / (now - t_last);
                t_last = now;
                step_last = r->s.step;
                progress_emit(&pr, "running", progress_record(r, rate));
            }
            if (now - r->t_checkpoint >= o->checkpoint_wall)
                want_checkpoint = 1;
        }
        if (want_checkpoint) {
            rc = checkpoint(r);
            if (rc)
                return rc;
        }
    }
    in_loop = 0;
    if (dem_traj_flush(&r->strobe))
        return traj_fail(&r->strobe);
    rc = checkpoint(r); /* the final state */
    if (rc)
        return rc;

    const double now = cli_now_s(), wall = now - r->wall_start, loop = now - t_loop;
    const double steps = (double)(r->s.step - step_loop);
    const double per = steps > 0 ? 1e9 / (steps * (double)r->s.n) : 0.0;
    rate = loop > 0.0 ? steps / loop : 0.0;
    struct dem_coordination cz;
    if (dem_shear_coordination(&r->sh, &r->s, &cz))
        return RUN_EXIT_INTERNAL;
    char packing[2200];
    snprintf(packing, sizeof packing, "%s/%s", r->dir,
             p->packing[0] && !dem_file_is_hdf5(p->packing) ? "packing.data" : "packing.h5");
    json_t *res = json_pack(
        "{s:s, s:i, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:I, s:f, s:f, s:f, s:f, s:I, s:f, s:s}",
        "format", "demq-result", "format_version", 1, "cycles", (json_int_t)r->sh.cycle, "steps",
        (json_int_t)r->s.step, "phi", dem_shear_phi(&r->sh), "pressure_cycle_mean", r->last_p_mean,
        "z", cz.z, "H", r->sh.H, "L", r->sh.L, "n_quarter", (json_int_t)q, "dgamma", r->sh.dgamma,
        "barostat_time", r->sh.tau_p, "t_acoustic", r->sh.t_acoustic, "t_cycle", r->sh.t_cycle,
        "n_boundary", (json_int_t)r->sh.n_boundary, "wall_s", wall, "packing", packing);
    if (res) {
        /* this process's share: a resumed job reports the part it ran */
        json_object_set_new(res, "steps_this_process", json_integer((json_int_t)steps));
        json_object_set_new(res, "checkpoints_this_process",
                            json_integer((json_int_t)r->n_checkpoints));
        json_object_set_new(res, "checkpoint_s_this_process", json_real(r->checkpoint_s));
        json_object_set_new(res, "checkpoint_bytes_last",
                            json_integer((json_int_t)r->checkpoint_bytes));
        json_object_set_new(res, "ns_per_particle_step", json_real(per * loop));
        json_object_set_new(res, "threads", json_integer(dem_system_threads(&r->s)));
        json_object_set_new(res, "kernel", json_string(dem_contact_kernel_name()));
        json_object_set_new(
            res, "split_ns_per_particle_step",
            json_pack("{s:f, s:f, s:f, s:f}", "neighbour_list", per * r->s.timing.neigh_s,
                      "forces", per * r->s.timing.forces_s, "integration_and_protocol",
                      per * (t_steps - r->s.timing.neigh_s - r->s.timing.forces_s), "output",
                      per * (loop - t_steps)));
    }
    rc = res ? write_json_file(jpath(r, "result.json"), res, 1) : RUN_EXIT_INTERNAL;
    if (!rc) {
        json_t *fin = progress_record(r, rate);
        progress_emit(&pr, "finished", fin);
        rc = cli_print_json(json_incref(res));
    }
    json_decref(res);
    return rc;
}

int cmd_run(int argc, char **argv)
{
    struct run_opts o;
    int rc = parse(argc, argv, &o);
    if (rc) {
        free(o.p.hires);
        return rc < 0 ? 0 : rc;
    }
    struct run *r = calloc(1, sizeof *r);
    if (!r)
        return RUN_EXIT_INTERNAL;
    r->o = &o;
    snprintf(r->dir, sizeof r->dir, "%s", o.job_dir);
    struct stat st;
    const int has_params = stat(jpath(r, "params.json"), &st) == 0;
    const int finished = stat(jpath(r, "result.json"), &st) == 0;
    if (has_params)
        rc = merge_params(jpath(r, "params.json"), &o);
    else if (!o.has_mu || !o.has_gamma || !o.has_seed) {
        fprintf(stderr, "demq-engine run: a new job needs --mu, --gamma and --seed; see "
                        "'demq-engine run --help'\n");
        rc = EX_USAGE;
    }
    if (!rc && !has_params && o.p.packing[0])
        rc = peek_packing_size(&o);
    if (!rc)
        rc = check_params(&o);
    if (!rc && finished) {
        fprintf(stderr, "demq-engine run: job '%s' is finished (result.json); nothing to do\n",
                r->dir);
    } else if (!rc) {
        r->resumable = has_params;
        rc = make_dir(r->dir);
        r->params_json = rc ? NULL : params_json(&o.p);
        if (!rc && !r->params_json)
            rc = RUN_EXIT_INTERNAL;
        if (!rc && !has_params)
            rc = write_json_file(jpath(r, "params.json"), r->params_json, 1);
        if (!rc) {
            install_signals();
            rc = run_job(r);
        }
        json_decref(r->params_json);
    }
    dem_traj_release(&r->strobe);
    if (r->hires_open)
        dem_traj_release(&r->hires);
    dem_shear_release(&r->sh);
    dem_history_release(&r->hist);
    if (r->s.n)
        dem_system_release(&r->s);
    free(r->prev_x);
    free(o.p.hires);
    free(r);
    return rc;
}
