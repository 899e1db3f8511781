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
    "per (mu, Gamma), seeds pooled: phi_0, phi_f (mean phi over the last 10% of cycles), its\n"
    "drift over the last half and a stationary flag, the G_s tail xi (counts summed over\n"
    "seeds, refitted), the time-averaged MSD at two lags; per mu: Gamma_opt (argmax phi_f),\n"
    "Gamma_nc (phi_f back to phi_0 above Gamma_opt), Gamma_C (xi falls through the crossover\n"
    "value), Gamma_ela (largest Gamma up to which the MSD is caged). Interpolated linearly in\n"
    "Gamma between the sweep's points. Prints one JSON object.\n"
    "\n"
    "  --output OUTDIR          where sweep.h5 and sweep.csv go (created if missing)\n"
    "  --stationary-drift D     stationary: |phi drift over the last half| < D (default 1e-3)\n"
    "  --xi-crossover XI        xi at Gamma_C (default 1.58, the paper's)\n"
    "  --caged-ratio R          caged: MSD(100) / MSD(10) < R (default 2)\n"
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
        {NULL, 0, NULL, NULL, NULL, NULL}};
    int n_jobs = 0;
    int rc = dem_cli_parse("analyze-sweep", sweep_usage, argc, argv, opts, &n_jobs);
    if (!rc && (!o->output || n_jobs == 0))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze-sweep",
                          "--output and at least one job directory are required; see "
                          "'demq-engine analyze-sweep --help'");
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
        int err = dem_sweep_read_job(path, &jobs[k], msg, sizeof msg);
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
    for (size_t a = 0; !rc && a < *n_pts;) {
        size_t b = a;
        while (b < *n_pts && pts[b].mu == pts[a].mu)
            b++;
        rc = dem_sweep_state(b - a, pts + a, &o->r, &sts[(*n_sts)++]);
        a = b;
    }
    free(group);
    return rc;
}

static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *summary(const struct sweep_opts *o, const struct dem_sweep_state *s, size_t n_sts,
                       size_t n_pts)
{
    json_t *states = json_array();
    for (size_t k = 0; k < n_sts; k++)
        json_array_append_new(
            states,
            json_pack("{s:o, s:o, s:o, s:b, s:o, s:o, s:o, s:o, s:o, s:o}", "mu", num(s[k].mu),
                      "phi_0", num(s[k].phi_0), "gamma_opt", num(s[k].gamma_opt), "is_opt_at_edge",
                      s[k].is_opt_at_edge, "gamma_nc", num(s[k].gamma_nc), "gamma_c",
                      num(s[k].gamma_c), "gamma_c_lo", num(s[k].gamma_c_lo), "gamma_c_hi",
                      num(s[k].gamma_c_hi), "gamma_c_no_rattlers", num(s[k].gamma_c_no_rattlers),
                      "gamma_ela", num(s[k].gamma_ela)));
    return json_pack("{s:s, s:s, s:i, s:I, s:o}", "command", "analyze-sweep", "output", o->output,
                     "n_jobs", o->n_jobs, "n_points", (json_int_t)n_pts, "state", states);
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
        rc = dem_cli_print_json(summary(&o, sts, n_sts, n_pts));
    for (size_t k = 0; jobs && k < n; k++)
        dem_sweep_job_release(&jobs[k]);
    free(jobs);
    free(pts);
    free(sts);
    return rc;
}
