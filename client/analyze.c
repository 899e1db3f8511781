/* analyze.c - demq analyze: demq-engine analyze on each selected job's directory (this
 * machine's state directory), then, for a sweep or several jobs, demq-engine analyze-sweep, then
 * scripts/plot-analysis. The daemon is only asked which jobs and where; it never reads a
 * trajectory, and neither does this file (the engine does). */
#include "demq.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct analysis {
    const char *sweep, *transient_text;
    double transient;
    int is_no_plot;
    char sdir[PATH_MAX], engine[PATH_MAX], out[PATH_MAX];
    char **dirs; /* the job directories analysed */
    size_t n_dirs, n_failed;
};

/* the daemon's state directory and engine, which must be on this machine */
static int where_daemon_runs(struct demq_ctx *ctx, struct analysis *a)
{
    json_t *status;
    int rc = demq_api(ctx, "GET", "/v1/status", NULL, &status);
    if (rc)
        return rc;
    snprintf(a->sdir, sizeof a->sdir, "%s", demq_str(status, "state_dir"));
    snprintf(a->engine, sizeof a->engine, "%s", demq_str(status, "engine"));
    json_decref(status);
    if (access(a->engine, X_OK) != 0 || access(a->sdir, R_OK) != 0) {
        fprintf(stderr,
                "demq: the daemon's engine '%s' or state directory '%s' is not on this "
                "machine: run demq analyze where the daemon runs\n",
                a->engine, a->sdir);
        return DEMQ_RC_FAILED;
    }
    return 0;
}

/* --output, else <state-dir>/analysis/NAME, job-KEY or selection */
static void output_dir(struct analysis *a, json_t *jobs, const char *output)
{
    if (output)
        snprintf(a->out, sizeof a->out, "%s", output);
    else if (a->sweep)
        snprintf(a->out, sizeof a->out, "%.3000s/analysis/%s", a->sdir, a->sweep);
    else if (json_array_size(jobs) == 1)
        snprintf(a->out, sizeof a->out, "%.3000s/analysis/job-%s", a->sdir,
                 demq_str(json_array_get(jobs, 0), "key"));
    else
        snprintf(a->out, sizeof a->out, "%.3000s/analysis/selection", a->sdir);
}

static void analyze_job(struct analysis *a, json_t *j)
{
    char jdir[PATH_MAX], traj[PATH_MAX], tr[64];
    const char *state = demq_str(j, "state");
    printf("job %lld (mu %g, Gamma %g, seed %lld, %s): ", demq_int(j, "id"), demq_num(j, "mu"),
           demq_num(j, "gamma"), demq_int(j, "seed"), state);
    if (demq_job_dir(jdir, sizeof jdir, a->sdir, j) ||
        demq_path_join(traj, sizeof traj, jdir, DEMQ_JOB_TRAJ) || access(traj, R_OK) != 0) {
        printf("no trajectory yet, skipped\n");
        return;
    }
    snprintf(tr, sizeof tr, "%.17g", a->transient);
    char *av[] = {a->engine, "analyze", "--job-dir", jdir, a->transient_text ? "--transient" : NULL,
                  tr,        NULL};
    int st = demq_run_wait(av, 1);
    if (st == DEMQ_EXIT_NOINPUT && !strcmp(state, "running")) {
        printf("no complete trajectory segment yet, skipped\n");
        return;
    }
    if (st) {
        printf("analysis failed (exit %d, message above)\n", st);
        a->n_failed++;
        return;
    }
    printf("%s/%s%s\n", jdir, DEMQ_JOB_ANALYSIS,
           strcmp(state, "running") ? "" : " (so far: the job is running)");
    a->dirs[a->n_dirs] = demq_xcalloc(strlen(jdir) + 1, 1);
    memcpy(a->dirs[a->n_dirs++], jdir, strlen(jdir));
}

/* analyze-sweep over the jobs analysed: 0, or 1 if it failed; sweep_h5 is set on success */
static int analyze_sweep(struct analysis *a, char *sweep_h5, size_t cap)
{
    char **av = demq_xcalloc(a->n_dirs + 7, sizeof *av), tr[64];
    size_t k = 0;
    av[k++] = a->engine;
    av[k++] = "analyze-sweep";
    av[k++] = "--output";
    av[k++] = a->out;
    if (a->transient_text) { /* the sweep's rate fit cuts the transient where the jobs' G_s did */
        snprintf(tr, sizeof tr, "%.17g", a->transient);
        av[k++] = "--transient";
        av[k++] = tr;
    }
    for (size_t d = 0; d < a->n_dirs; d++)
        av[k++] = a->dirs[d];
    int st = demq_run_wait(av, 1);
    free(av);
    if (st) {
        printf("sweep analysis failed (exit %d, message above)\n", st);
        return DEMQ_RC_FAILED;
    }
    snprintf(sweep_h5, cap, "%s/sweep.h5", a->out);
    printf("sweep: %s/sweep.h5 and sweep.csv (phi_f, compaction rate, Gamma_opt and Gamma_nc "
           "with seed-bootstrap intervals, Gamma_C, Gamma_ela per mu; a warning above for each "
           "point whose runs are too short for the transient cut, is_transient_cut 0 there, "
           "and each mu without a bootstrap, is_boot 0)\n",
           a->out);
    return 0;
}

static void plot(struct analysis *a, const char *sweep_h5)
{
    char script[PATH_MAX], figs[PATH_MAX + 16];
    demq_find_script("plot-analysis", "DEMQ_PLOT_ANALYSIS", script, sizeof script);
    snprintf(figs, sizeof figs, "%s/figures", a->out);
    if (!*script || access("/usr/bin/python3", X_OK) != 0) {
        printf("No figures: scripts/plot-analysis or /usr/bin/python3 was not found; with "
               "Debian's python3-h5py and python3-matplotlib run\n"
               "  /usr/bin/python3 scripts/plot-analysis --output %s JOBDIR...\n",
               figs);
        return;
    }
    char **av = demq_xcalloc(a->n_dirs + 7, sizeof *av);
    size_t k = 0;
    av[k++] = "/usr/bin/python3";
    av[k++] = script;
    av[k++] = "--output";
    av[k++] = figs;
    if (*sweep_h5) {
        av[k++] = "--sweep";
        av[k++] = (char *)sweep_h5;
    }
    for (size_t d = 0; d < a->n_dirs; d++)
        av[k++] = a->dirs[d];
    int st = demq_run_wait(av, 1);
    free(av);
    if (st)
        printf("No figures (see the message above): install Debian's python3-h5py and "
               "python3-matplotlib (apt-get install python3-h5py python3-matplotlib)\n");
    else
        printf("figures: %s/\n", figs);
}

static int analyze_all(struct analysis *a, json_t *jobs)
{
    if (demq_mkdir_p(a->out, 0755)) { /* the engine makes only the last directory */
        fprintf(stderr, "demq: cannot create '%s': %s\n", a->out, strerror(errno));
        return DEMQ_RC_FAILED;
    }
    size_t i;
    json_t *j;
    a->dirs = demq_xcalloc(json_array_size(jobs) + 1, sizeof *a->dirs);
    json_array_foreach(jobs, i, j) analyze_job(a, j);
    int rc = a->n_failed ? DEMQ_RC_FAILED : 0;
    char sweep_h5[PATH_MAX + 16] = "";
    if (a->n_dirs && (a->sweep || a->n_dirs > 1) && analyze_sweep(a, sweep_h5, sizeof sweep_h5))
        rc = DEMQ_RC_FAILED;
    if (a->n_dirs && !a->is_no_plot)
        plot(a, sweep_h5);
    for (size_t d = 0; d < a->n_dirs; d++)
        free(a->dirs[d]);
    free(a->dirs);
    if (!a->n_dirs && !a->n_failed) {
        printf("nothing to analyse yet: no job has a trajectory\n");
        return DEMQ_RC_FAILED;
    }
    return rc;
}

int demq_cmd_analyze(struct demq_ctx *ctx, int argc, char **argv)
{
    static struct analysis a; /* static: its paths are large */
    const char *output = NULL;
    const struct demq_opt opts[] = {{"sweep", DEMQ_OPT_STR, &a.sweep},
                                    {"output", DEMQ_OPT_STR, &output},
                                    {"transient", DEMQ_OPT_STR, &a.transient_text},
                                    {"no-plot", DEMQ_OPT_FLAG, &a.is_no_plot},
                                    DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, INT_MAX, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (a.transient_text && demq_opt_real(ctx, "--transient", a.transient_text, &a.transient))
        return DEMQ_RC_USAGE;
    if (a.transient < 0)
        return demq_usage_error(ctx, "--transient: a number >= 0, not '%s'", a.transient_text);
    json_t *jobs;
    if ((rc = demq_select_jobs(ctx, pos, n_pos, a.sweep, 0, &jobs, NULL)))
        return rc;
    if (!(rc = where_daemon_runs(ctx, &a))) {
        output_dir(&a, jobs, output);
        rc = analyze_all(&a, jobs);
    }
    json_decref(jobs);
    return rc;
}
