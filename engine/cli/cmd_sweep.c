/* cmd_sweep.c - demq-engine analyze-sweep: the sweep level (sweep.c) over job directories
 * already analysed by `demq-engine analyze`: phi_f per (mu, Gamma) point, seeds pooled, and
 * the state diagram per mu, into OUTDIR/sweep.h5 and OUTDIR/sweep.csv. It reads each job's
 * analysis.h5 only (its parameters are there). Prints one JSON object.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "dem.h"

static const char sweep_usage[] =
    "usage: demq-engine analyze-sweep --output OUTDIR [options] JOBDIR...\n"
    "\n"
    "Reads JOBDIR/analysis.h5 of each job (run 'demq-engine analyze' on it first) and writes\n"
    "OUTDIR/sweep.h5 and OUTDIR/sweep.csv (schema/analysis.md; rules in docs/analysis.md):\n"
    "per (mu, Gamma), seeds pooled: phi_0, phi_f (mean phi over the last 10% of cycles), the\n"
    "compaction rate dphi/dt_w fitted after the transient (t_w Gamma >= 20, the paper's; the\n"
    "last half, with a warning, where fewer than max(10, T/10) cycles follow it), the drift of\n"
    "phi over the last half and a stationary flag, the G_s tail xi (counts summed over seeds,\n"
    "refitted), the time-averaged MSD at two lags; per mu: Gamma_opt (argmax phi_f), Gamma_nc\n"
    "(the rate falls to <= 0 above Gamma_opt; gamma_nc_phi0: phi_f back to phi_0), both with\n"
    "seed-bootstrap percentiles, Gamma_C (xi falls through the crossover value), Gamma_ela\n"
    "(largest Gamma up to which the MSD is caged). Gamma_C is cross-checked three ways: where\n"
    "the aging slope d ln Dx2(1) / d ln t_w after the transient rises above S, where the MSD\n"
    "exponent at lags >= 10 rises to A, where D2min(0*) / D2min(+Gamma) of the hires cycles\n"
    "after the transient rises to 1 (NaN without hires cycles); each with a seed bootstrap,\n"
    "and a flag saying whether the four agree. Interpolated linearly in Gamma between the\n"
    "sweep's points. Prints one JSON object.\n"
    "\n"
    "  --output OUTDIR          where sweep.h5 and sweep.csv go (created if missing)\n"
    "  --stationary-drift D     stationary: |drift| + Z x its error < D (default 1e-4)\n"
    "  --stationary-z Z         (default 2)\n"
    "  --stationary-fraction F  Gamma_opt stationary: drift of it and its neighbours < F x\n"
    "                           the phi_f difference that decides it (default 0.25)\n"
    "  --transient T            the transient ends at t_w Gamma = T (default 20, the paper's)\n"
    "  --transient-min-cycles C cycles needed after it (default 10, and at least T/10)\n"
    "  --bootstrap B            seed-bootstrap replicates (default 2000; 0: none)\n"
    "  --bootstrap-seed S       its random stream's seed (default 20)\n"
    "  --xi-crossover XI        xi at Gamma_C (default 1.58, the paper's)\n"
    "  --caged-ratio R          caged: MSD(100) / MSD(10) < R (default 2)\n"
    "  --aging-slope S          Gamma_C^aging: d ln Dx2(1) / d ln t_w rises above S (default\n"
    "                           -0.05: a tenth of Dx2(1) lost per decade of t_w)\n"
    "  --msd-alpha A            Gamma_C^MSD: d ln Dr2 / d ln t rises to A (default 0.9)\n"
    "  --msd-lag-min L          ... over the lags >= L (default 10) ...\n"
    "  --msd-min-origins O      ... whose mean has at least O origins (default 3)\n"
    "  --d2min-ratio Q          Gamma_C^D2min: D2min(0*) / D2min(+Gamma) rises to Q (default 1)\n"
    "\n"
    "exit status: 0 done, 64 usage, 65 a malformed analysis.h5 or jobs that do not fit\n"
    "together, 66 a job directory or its analysis.h5 missing, 1 internal or I/O error.\n"
    "\n"
    "example: demq-engine analyze-sweep --output fig3 runs/*\n";

struct sweep_opts {
    const char *output;
    struct dem_sweep_rules r;
    int n_jobs;
    char **jobs;
};

static int parse(int argc, char **argv, struct sweep_opts *o)
{
    memset(o, 0, sizeof *o);
    dem_sweep_rules_defaults(&o->r);
    const struct dem_cli_opt opts[] = {
        {"output", DEM_CLI_STRING, &o->output, NULL, NULL, NULL},
        {"stationary-drift", DEM_CLI_REAL, &o->r.stationary_drift, NULL, NULL, NULL},
        {"xi-crossover", DEM_CLI_REAL, &o->r.xi_crossover, NULL, NULL, NULL},
        {"caged-ratio", DEM_CLI_REAL, &o->r.caged_ratio, NULL, NULL, NULL},
        {"stationary-z", DEM_CLI_REAL, &o->r.stationary_z, NULL, NULL, NULL},
        {"stationary-fraction", DEM_CLI_REAL, &o->r.stationary_fraction, NULL, NULL, NULL},
        {"transient", DEM_CLI_REAL, &o->r.transient, NULL, NULL, NULL},
        {"transient-min-cycles", DEM_CLI_COUNT, &o->r.transient_min_cycles, NULL, NULL, NULL},
        {"bootstrap", DEM_CLI_COUNT, &o->r.boot_replicates, NULL, NULL, NULL},
        {"bootstrap-seed", DEM_CLI_COUNT, &o->r.boot_seed, NULL, NULL, NULL},
        {"aging-slope", DEM_CLI_REAL, &o->r.aging_slope, NULL, NULL, NULL},
        {"msd-alpha", DEM_CLI_REAL, &o->r.msd_alpha, NULL, NULL, NULL},
        {"msd-lag-min", DEM_CLI_COUNT, &o->r.msd_lag_min, NULL, NULL, NULL},
        {"msd-min-origins", DEM_CLI_COUNT, &o->r.msd_min_origins, NULL, NULL, NULL},
        {"d2min-ratio", DEM_CLI_REAL, &o->r.d2min_ratio, NULL, NULL, NULL},
        {NULL, 0, NULL, NULL, NULL, NULL}};
    int n_jobs = 0;
    int rc = dem_cli_parse("analyze-sweep", sweep_usage, argc, argv, opts, &n_jobs);
    if (!rc && (!o->output || n_jobs == 0))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze-sweep",
                          "--output and at least one job directory are required; see "
                          "'demq-engine analyze-sweep --help'");
    if (!rc && !(o->r.stationary_drift > 0.0 && o->r.stationary_z >= 0.0 &&
                 o->r.stationary_fraction > 0.0 && o->r.transient >= 0.0))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze-sweep",
                          "--stationary-drift and --stationary-fraction must be > 0, "
                          "--stationary-z and --transient >= 0");
    o->n_jobs = n_jobs;
    o->jobs = argv + 1;
    return rc;
}

static int cmp_job(const void *a, const void *b)
{
    const struct dem_sweep_job *x = a, *y = b;
    if (x->mu != y->mu)
        return x->mu < y->mu ? -1 : 1;
    if (x->gamma != y->gamma)
        return x->gamma < y->gamma ? -1 : 1;
    return (x->seed > y->seed) - (x->seed < y->seed);
}

static int read_jobs(const struct sweep_opts *o, struct dem_sweep_job *jobs)
{
    for (int k = 0; k < o->n_jobs; k++) {
        char path[PATH_MAX], msg[512];
        if (demq_path_join(path, sizeof path, o->jobs[k], DEMQ_JOB_ANALYSIS))
            return dem_cli_fail(DEMQ_EXIT_USAGE, "analyze-sweep", "path too long: '%s'",
                                o->jobs[k]);
        struct stat st;
        if (stat(path, &st) != 0) {
            fprintf(stderr,
                    "demq-engine analyze-sweep: no '%s' (run 'demq-engine analyze --job-dir %s' "
                    "first)\n",
                    path, o->jobs[k]);
            return DEMQ_EXIT_NOINPUT;
        }
        int err = dem_sweep_read_job(path, &o->r, &jobs[k], msg, sizeof msg);
        if (err) {
            fprintf(stderr, "demq-engine analyze-sweep: %s\n", msg);
            return err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
        }
    }
    return 0;
}

/* Pools the sorted jobs into points (same mu and Gamma) and the points into states (same mu). */
static int reduce(const struct sweep_opts *o, struct dem_sweep_job *jobs,
                  struct dem_sweep_point *pts, size_t *n_pts, struct dem_sweep_state *sts,
                  size_t *n_sts)
{
    const size_t n = (size_t)o->n_jobs;
    /* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers, one per job */
    const struct dem_sweep_job **group = malloc(n * sizeof *group);
    if (!group)
        return DEM_ENOMEM;
    *n_pts = *n_sts = 0;
    int rc = DEM_OK;
    for (size_t a = 0; !rc && a < n;) {
        size_t b = a;
        while (b < n && jobs[b].mu == jobs[a].mu && jobs[b].gamma == jobs[a].gamma) {
            group[b - a] = &jobs[b];
            b++;
        }
        rc = dem_sweep_pool(b - a, group, &o->r, &pts[(*n_pts)++]);
        a = b;
    }
    size_t j0 = 0; /* the first job of the mu */
    for (size_t a = 0; !rc && a < *n_pts;) {
        size_t b = a;
        while (b < *n_pts && pts[b].mu == pts[a].mu)
            b++;
        rc = dem_sweep_state(b - a, pts + a, &o->r, &sts[*n_sts]);
        if (!rc)
            rc = dem_sweep_bootstrap(b - a, pts + a, jobs + j0, &o->r, &sts[*n_sts]);
        if (!rc)
            dem_sweep_agree(&sts[*n_sts]);
        (*n_sts)++;
        for (size_t k = a; k < b; k++)
            j0 += pts[k].n_jobs;
        a = b;
    }
    free(group);
    return rc;
}

static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* The seed-bootstrap numbers of a state, added to its JSON object o. */
static void add_boot(json_t *o, const struct dem_sweep_state *s)
{
    json_object_set_new(o, "gamma_nc_phi0", num(s->gamma_nc_phi0));
    json_object_set_new(o, "is_opt_stationary", json_boolean(s->is_opt_stationary));
    json_object_set_new(o, "opt_delta", num(s->opt_delta));
    json_object_set_new(o, "opt_drift", num(s->opt_drift));
    json_object_set_new(o, "is_boot", json_boolean(s->is_boot));
    json_object_set_new(o, "n_seeds_min", json_integer((json_int_t)s->n_seeds_min));
    const double v[10] = {s->gamma_opt_p025,  s->gamma_opt_p16,     s->gamma_opt_p84,
                          s->gamma_opt_p975,  s->gamma_opt_defined, s->gamma_nc_p025,
                          s->gamma_nc_p16,    s->gamma_nc_p84,      s->gamma_nc_p975,
                          s->gamma_nc_defined};
    static const char *const name[10] = {
        "gamma_opt_p025", "gamma_opt_p16", "gamma_opt_p84", "gamma_opt_p975", "gamma_opt_defined",
        "gamma_nc_p025",  "gamma_nc_p16",  "gamma_nc_p84",  "gamma_nc_p975",  "gamma_nc_defined"};
    for (int k = 0; k < 10; k++)
        json_object_set_new(o, name[k], num(v[k]));
}

/* Gamma_C's bootstrap and its cross-checks, added to a state's JSON object o. */
static void add_checks(json_t *o, const struct dem_sweep_state *s)
{
    const double v[] = {
        s->gamma_c_p025,          s->gamma_c_p16,       s->gamma_c_p84,       s->gamma_c_p975,
        s->gamma_c_defined,       s->gamma_c_aging,     s->gamma_c_aging_lo,  s->gamma_c_aging_hi,
        s->gamma_c_aging_p025,    s->gamma_c_aging_p16, s->gamma_c_aging_p84, s->gamma_c_aging_p975,
        s->gamma_c_aging_defined, s->gamma_c_msd,       s->gamma_c_msd_lo,    s->gamma_c_msd_hi,
        s->gamma_c_msd_p025,      s->gamma_c_msd_p16,   s->gamma_c_msd_p84,   s->gamma_c_msd_p975,
        s->gamma_c_msd_defined,   s->gamma_c_d2min,     s->gamma_c_d2min_lo,  s->gamma_c_d2min_hi,
        s->gamma_c_d2min_p025,    s->gamma_c_d2min_p16, s->gamma_c_d2min_p84, s->gamma_c_d2min_p975,
        s->gamma_c_d2min_defined, s->gamma_c_agree_lo,  s->gamma_c_agree_hi};
    static const char *const name[] = {
        "gamma_c_p025",          "gamma_c_p16",       "gamma_c_p84",       "gamma_c_p975",
        "gamma_c_defined",       "gamma_c_aging",     "gamma_c_aging_lo",  "gamma_c_aging_hi",
        "gamma_c_aging_p025",    "gamma_c_aging_p16", "gamma_c_aging_p84", "gamma_c_aging_p975",
        "gamma_c_aging_defined", "gamma_c_msd",       "gamma_c_msd_lo",    "gamma_c_msd_hi",
        "gamma_c_msd_p025",      "gamma_c_msd_p16",   "gamma_c_msd_p84",   "gamma_c_msd_p975",
        "gamma_c_msd_defined",   "gamma_c_d2min",     "gamma_c_d2min_lo",  "gamma_c_d2min_hi",
        "gamma_c_d2min_p025",    "gamma_c_d2min_p16", "gamma_c_d2min_p84", "gamma_c_d2min_p975",
        "gamma_c_d2min_defined", "gamma_c_agree_lo",  "gamma_c_agree_hi"};
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
        json_object_set_new(o, name[k], num(v[k]));
    json_object_set_new(o, "gamma_c_n_defined", json_integer(s->gamma_c_n_defined));
    json_object_set_new(o, "gamma_c_agree", json_integer(s->gamma_c_agree));
    json_object_set_new(o, "d2min_n_points", json_integer((json_int_t)s->d2min_n_points));
}

static json_t *summary(const struct sweep_opts *o, const struct dem_sweep_state *s, size_t n_sts,
                       const struct dem_sweep_point *p, size_t n_pts)
{
    json_t *states = json_array();
    size_t n_short = 0;
    for (size_t k = 0; k < n_pts; k++)
        n_short += !p[k].is_transient_cut;
    for (size_t k = 0; k < n_sts; k++) {
        json_t *st = json_pack(
            "{s:o, s:o, s:o, s:b, s:o, s:o, s:o, s:o, s:o, s:o}", "mu", num(s[k].mu), "phi_0",
            num(s[k].phi_0), "gamma_opt", num(s[k].gamma_opt), "is_opt_at_edge",
            s[k].is_opt_at_edge, "gamma_nc", num(s[k].gamma_nc), "gamma_c", num(s[k].gamma_c),
            "gamma_c_lo", num(s[k].gamma_c_lo), "gamma_c_hi", num(s[k].gamma_c_hi),
            "gamma_c_no_rattlers", num(s[k].gamma_c_no_rattlers), "gamma_ela", num(s[k].gamma_ela));
        add_boot(st, &s[k]);
        add_checks(st, &s[k]);
        json_array_append_new(states, st);
    }
    return json_pack("{s:s, s:s, s:i, s:I, s:I, s:o}", "command", "analyze-sweep", "output",
                     o->output, "n_jobs", o->n_jobs, "n_points", (json_int_t)n_pts,
                     "n_points_transient_short", (json_int_t)n_short, "state", states);
}

/* On stderr: the points whose runs are too short for the transient cut, the mu without a
 * bootstrap. */
static void warn(const struct sweep_opts *o, const struct dem_sweep_job *jobs,
                 const struct dem_sweep_point *p, size_t n_pts, const struct dem_sweep_state *s,
                 size_t n_sts)
{
    size_t j0 = 0;
    for (size_t k = 0; k < n_pts; j0 += p[k].n_jobs, k++) {
        if (p[k].is_transient_cut)
            continue;
        uint64_t t_min = jobs[j0].n_frames;
        for (size_t j = j0; j < j0 + p[k].n_jobs; j++)
            t_min = jobs[j].n_frames < t_min ? jobs[j].n_frames : t_min;
        fprintf(stderr,
                "demq-engine analyze-sweep: warning: mu %g, Gamma %g: a run of %llu cycles "
                "does not leave max(%llu, T/10) cycles after the transient t_w Gamma = %g "
                "(t_w %g): its rate and drift are fitted over the last half "
                "(is_transient_cut 0)\n",
                p[k].mu, p[k].gamma, (unsigned long long)(t_min ? t_min - 1 : 0),
                (unsigned long long)o->r.transient_min_cycles, o->r.transient,
                ceil(o->r.transient / p[k].gamma));
    }
    for (size_t k = 0; k < n_sts; k++)
        if (!s[k].is_boot && o->r.boot_replicates > 0)
            fprintf(stderr,
                    "demq-engine analyze-sweep: warning: mu %g: a point has only %zu seed: no "
                    "seed-bootstrap interval for Gamma_opt, Gamma_nc and the Gamma_C (NaN, "
                    "is_boot 0)\n",
                    s[k].mu, s[k].n_seeds_min);
    for (size_t k = 0; k < n_sts; k++)
        if (s[k].d2min_n_points == 0)
            fprintf(stderr,
                    "demq-engine analyze-sweep: warning: mu %g: no job has a hires cycle after "
                    "its transient cut: Gamma_C^D2min is NaN (d2min_n_points 0)\n",
                    s[k].mu);
}

static int write_outputs(const struct sweep_opts *o, const struct dem_sweep_point *pts,
                         size_t n_pts, const struct dem_sweep_state *sts, size_t n_sts)
{
    char h5[PATH_MAX], csv[PATH_MAX], msg[512];
    if (demq_path_join(h5, sizeof h5, o->output, "sweep.h5") ||
        demq_path_join(csv, sizeof csv, o->output, "sweep.csv"))
        return dem_cli_fail(DEMQ_EXIT_USAGE, "analyze-sweep", "path too long: '%s'", o->output);
    if (mkdir(o->output, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "demq-engine analyze-sweep: cannot create '%s': %s\n", o->output,
                strerror(errno));
        return DEMQ_EXIT_INTERNAL;
    }
    int err = dem_sweep_write(h5, pts, n_pts, sts, n_sts, &o->r, (const char *const *)o->jobs,
                              (size_t)o->n_jobs, msg, sizeof msg);
    if (!err)
        err = dem_sweep_write_csv(csv, pts, n_pts, sts, n_sts, msg, sizeof msg);
    if (err) {
        fprintf(stderr, "demq-engine analyze-sweep: %s\n", msg);
        return DEMQ_EXIT_INTERNAL;
    }
    return 0;
}

int dem_cmd_sweep(int argc, char **argv)
{
    struct sweep_opts o;
    int rc = parse(argc, argv, &o);
    if (rc)
        return rc == DEM_CLI_HELP ? 0 : rc;
    const size_t n = (size_t)o.n_jobs;
    struct dem_sweep_job *jobs = calloc(n, sizeof *jobs);
    struct dem_sweep_point *pts = calloc(n, sizeof *pts);
    struct dem_sweep_state *sts = calloc(n, sizeof *sts);
    size_t n_pts = 0, n_sts = 0;
    if (!jobs || !pts || !sts) {
        fprintf(stderr, "demq-engine analyze-sweep: out of memory\n");
        rc = DEMQ_EXIT_INTERNAL;
    }
    if (!rc)
        rc = read_jobs(&o, jobs);
    if (!rc) {
        qsort(jobs, n, sizeof *jobs, cmp_job);
        int err = reduce(&o, jobs, pts, &n_pts, sts, &n_sts);
        if (err) {
            fprintf(stderr, "demq-engine analyze-sweep: %s\n",
                    err == DEM_ENOMEM ? "out of memory"
                                      : "the jobs of one point have different G_s bins");
            rc = err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
        }
    }
    if (!rc)
        rc = write_outputs(&o, pts, n_pts, sts, n_sts);
    if (!rc)
        warn(&o, jobs, pts, n_pts, sts, n_sts);
    if (!rc)
        rc = dem_cli_print_json(summary(&o, sts, n_sts, pts, n_pts));
    for (size_t k = 0; jobs && k < n; k++)
        dem_sweep_job_release(&jobs[k]);
    free(jobs);
    free(pts);
    free(sts);
    return rc;
}
