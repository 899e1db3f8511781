/* quickstart.c - demq quickstart: a daemon if none answers, a small demonstration sweep,
 * watched to the end, its summary on screen and in <state-dir>/quickstart.csv, and phi(t_w)
 * drawn by scripts/plot-phi (no plotting in C). The summary says where each job's files are. */
#include "demq.h"

#include <errno.h>
#include <string.h>
#include <unistd.h>

/* The phi(t_w) plots (scripts/plot-phi, $DEMQ_PLOT_PHI). Prints where the plot went, or how
 * to get one; never fails the quickstart. */
static void quickstart_plots(const char *sdir)
{
    char script[PATH_MAX];
    demq_find_script("plot-phi", "DEMQ_PLOT_PHI", script, sizeof script);
    if (!*script || access("/usr/bin/python3", X_OK) != 0) {
        printf("No plot: the plotting script (scripts/plot-phi) or /usr/bin/python3 was not "
               "found; with Debian's python3-h5py and python3-matplotlib run\n"
               "  /usr/bin/python3 scripts/plot-phi %s\n",
               sdir);
        return;
    }
    char *argv[] = {"/usr/bin/python3", script, (char *)sdir, NULL};
    if (demq_run_wait(argv, 0) != 0)
        printf("No plot (see the message above): install Debian's python3-h5py and "
               "python3-matplotlib, then run /usr/bin/python3 %s %s\n",
               script, sdir);
}

/* the sweep's request: the fixed grid and the options given, checked by the contract */
static int quickstart_request(struct demq_ctx *ctx, struct demq_job_opts *jo, json_t **req)
{
    struct demq_job_params p;
    demq_job_params_init(&p);
    *req = json_pack("{s:s, s:[f,f], s:[f,f,f], s:[i]}", "name", "quickstart", "mu", 0.1, 1.0,
                     "gamma", 0.02, 0.05, 0.1, "seeds", 1);
    int rc = demq_job_opts_apply(ctx, jo, &p, *req);
    demq_job_params_release(&p);
    if (rc) {
        json_decref(*req);
        *req = NULL;
    }
    return rc;
}

static int submit_quickstart(struct demq_ctx *ctx, const struct demq_job_opts *jo, json_t *req)
{
    json_t *r;
    int rc = demq_api(ctx, "POST", "/v1/sweeps", req, &r);
    if (rc)
        return rc;
    long long n = demq_int(r, "jobs"), c = demq_int(r, "created");
    json_decref(r);
    printf("sweep quickstart: mu 0.1 and 1, Gamma 0.02, 0.05 and 0.1, N %s, %s cycles, I 0.01: "
           "%lld jobs, %lld new, %lld already existed\n",
           jo->text[DEMQ_P_N], jo->text[DEMQ_P_CYCLES], n, c, n - c);
    return 0;
}

static int write_summary(struct demq_ctx *ctx, const char *dir, char *csv, size_t cap)
{
    if (demq_path_join(csv, cap, dir, "quickstart.csv")) {
        fprintf(stderr, "demq: the state directory's path '%s' is too long\n", dir);
        return DEMQ_RC_FAILED;
    }
    FILE *f = fopen(csv, "w");
    int rc = f ? demq_export_jobs(ctx, f, "quickstart", "csv") : DEMQ_RC_FAILED;
    if (!f || fclose(f) || rc) {
        fprintf(stderr, "demq: cannot write '%s': %s\n", csv, strerror(errno));
        return rc ? rc : DEMQ_RC_FAILED;
    }
    return 0;
}

static int summarise(struct demq_ctx *ctx)
{
    const struct demq_filter f = {.sweep = "quickstart"};
    json_t *jobs;
    char dir[PATH_MAX], csv[PATH_MAX];
    int rc = demq_list_jobs(ctx, &f, &jobs);
    if (rc)
        return rc;
    if ((rc = demq_daemon_state_dir(ctx, dir, sizeof dir)) ||
        (rc = write_summary(ctx, dir, csv, sizeof csv))) {
        json_decref(jobs);
        return rc;
    }
    struct demq_table t;
    demq_table_default(&t);
    printf("\n");
    demq_print_header(&t);
    size_t i, n = json_array_size(jobs), n_ok = 0;
    json_t *j;
    json_array_foreach(jobs, i, j)
    {
        demq_print_row(&t, j);
        n_ok += !strcmp(demq_str(j, "state"), "succeeded");
    }
    json_decref(jobs);
    printf("\n%zu of %zu jobs succeeded. Summary: %s\n"
           "Each job's files (params.json, result.json, traj/ H5MD trajectory, checkpoints/,\n"
           "attempts/*.log): %s/jobs/<key>/ ('demq show ID' prints the directory).\n"
           "The daemon keeps running: 'demq daemon status', 'demq daemon stop'.\n",
           n_ok, n, csv, dir);
    quickstart_plots(dir);
    return n_ok == n ? 0 : DEMQ_RC_FAILED;
}

int demq_cmd_quickstart(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *workers = NULL;
    struct demq_job_opts jo = {.priority = NULL};
    const struct demq_opt opts[] = {{"workers", DEMQ_OPT_STR, &workers},
                                    {"n", DEMQ_OPT_STR, &jo.text[DEMQ_P_N]},
                                    {"cycles", DEMQ_OPT_STR, &jo.text[DEMQ_P_CYCLES]},
                                    {"packing", DEMQ_OPT_STR, &jo.text[DEMQ_P_PACKING]},
                                    DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    uint64_t w;
    if (workers && demq_parse_u64(workers, &w))
        return demq_usage_error(ctx, "--workers: give a number from 0");
    if (!jo.text[DEMQ_P_N])
        jo.text[DEMQ_P_N] = "500";
    if (!jo.text[DEMQ_P_CYCLES])
        jo.text[DEMQ_P_CYCLES] = "10";
    jo.text[DEMQ_P_INERTIAL] = "0.01";
    json_t *req;
    if ((rc = quickstart_request(ctx, &jo, &req)))
        return rc;
    if ((rc = demq_daemon_start(ctx, workers))) {
        json_decref(req);
        return rc;
    }
    if ((rc = submit_quickstart(ctx, &jo, req)) || (rc = demq_watch(ctx, "quickstart", 1)))
        return rc;
    return summarise(ctx);
}
