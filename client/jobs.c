/* jobs.c - submit, sweep, ls and sweeps: putting jobs into the queue and listing them and the
 * sweeps (show.c shows one job). The parameters are checked by the contract before they are sent;
 * demqd checks them again. */
#include "demq.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define JOB_OPTS(jo)                                                                               \
    {"priority", DEMQ_OPT_STR, &(jo).priority},                                                    \
    {                                                                                              \
        "<job>", DEMQ_OPT_JOB, &(jo)                                                               \
    }

static void print_submitted(json_t *r)
{
    json_t *j = json_object_get(r, "job");
    printf("%s job %lld (key %s): mu %g, Gamma %g, seed %lld, %s\n",
           json_is_true(json_object_get(r, "created")) ? "submitted" : "already exists:",
           demq_int(j, "id"), demq_str(j, "key"), demq_num(j, "mu"), demq_num(j, "gamma"),
           demq_int(j, "seed"), demq_str(j, "state"));
}

static int post(struct demq_ctx *ctx, const char *path, json_t *req, void (*print)(json_t *))
{
    json_t *r;
    int rc = demq_api(ctx, "POST", path, req, &r);
    if (rc)
        return rc;
    if (ctx->is_json)
        demq_print_json(r);
    else
        print(r);
    json_decref(r);
    return 0;
}

static int submit(struct demq_ctx *ctx, const struct demq_job_opts *jo, const char *sweep)
{
    struct demq_job_params p;
    demq_job_params_init(&p);
    json_t *req = json_object();
    int rc = demq_job_opts_apply(ctx, jo, &p, req);
    if (!rc)
        rc = demq_job_params_usable(ctx, &p);
    demq_job_params_release(&p);
    if (rc) {
        json_decref(req);
        return rc;
    }
    if (sweep)
        json_object_set_new(req, "sweep", json_string(sweep));
    return post(ctx, "/v1/jobs", req, print_submitted);
}

int demq_cmd_submit(struct demq_ctx *ctx, int argc, char **argv)
{
    struct demq_job_opts jo = {.priority = NULL};
    const char *sweep = NULL;
    const struct demq_opt opts[] = {{"mu", DEMQ_OPT_STR, &jo.text[DEMQ_P_MU]},
                                    {"gamma", DEMQ_OPT_STR, &jo.text[DEMQ_P_GAMMA]},
                                    {"seed", DEMQ_OPT_STR, &jo.text[DEMQ_P_SEED]},
                                    {"sweep", DEMQ_OPT_STR, &sweep},
                                    JOB_OPTS(jo),
                                    DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (!jo.text[DEMQ_P_MU] || !jo.text[DEMQ_P_GAMMA] || !jo.text[DEMQ_P_SEED])
        return demq_usage_error(ctx, "--mu, --gamma and --seed are required");
    if (sweep && demq_opt_name(ctx, "--sweep", sweep))
        return DEMQ_RC_USAGE;
    return submit(ctx, &jo, sweep);
}

/* one value of a list into p (the contract's checks) and onto the array */
static int list_value(struct demq_ctx *ctx, struct demq_job_params *p, enum demq_param_id id,
                      const char *label, const char *text, json_t *values)
{
    int rc = demq_job_param_text(ctx, p, id, label, text);
    if (!rc)
        json_array_append_new(values, demq_job_param_json(p, id));
    return rc;
}

/* "a-b" of seeds: a <= b, at most 100000 of them */
static int seed_range(struct demq_ctx *ctx, struct demq_job_params *p, const char *label, char *t,
                      char *dash, json_t *values)
{
    *dash = 0;
    int rc = demq_job_param_text(ctx, p, DEMQ_P_SEED, label, t);
    uint64_t a = p->seed;
    if (!rc)
        rc = demq_job_param_text(ctx, p, DEMQ_P_SEED, label, dash + 1);
    if (rc)
        return rc;
    if (p->seed < a || p->seed - a >= 100000)
        return demq_usage_error(ctx, "%s: '%s-%s' is not a range a-b with a <= b", label, t,
                                dash + 1);
    for (uint64_t x = a; x <= p->seed; x++)
        json_array_append_new(values, json_integer((json_int_t)x));
    return 0;
}

/* "0,0.1,1" or, for seeds, "1-5,7": each value checked by the contract */
static int parse_list(struct demq_ctx *ctx, struct demq_job_params *p, enum demq_param_id id,
                      const char *label, const char *s, json_t **out)
{
    *out = json_array();
    char *copy = strdup(s), *save = NULL;
    int rc = copy ? 0 : DEMQ_RC_FAILED;
    for (char *t = copy ? strtok_r(copy, ",", &save) : NULL; t && !rc;
         t = strtok_r(NULL, ",", &save)) {
        char *dash = id == DEMQ_P_SEED ? strchr(t + 1, '-') : NULL;
        rc = dash ? seed_range(ctx, p, label, t, dash, *out)
                  : list_value(ctx, p, id, label, t, *out);
    }
    free(copy);
    if (!rc && !json_array_size(*out))
        rc = demq_usage_error(ctx, "%s: an empty list", label);
    if (rc) {
        json_decref(*out);
        *out = NULL;
    }
    return rc;
}

/* the contract's checks across parameters hold for every Gamma of the grid (the number of
 * cycles of a strain-length job depends on it) */
static int grid_usable(struct demq_ctx *ctx, struct demq_job_params *p, json_t *gammas)
{
    size_t i;
    json_t *g;
    json_array_foreach(gammas, i, g)
    {
        p->gamma = json_real_value(g);
        int rc = demq_job_params_usable(ctx, p);
        if (rc)
            return rc;
    }
    return 0;
}

static void print_sweep(json_t *r)
{
    long long n = demq_int(r, "jobs"), c = demq_int(r, "created");
    printf("sweep %s: %lld jobs, %lld new, %lld already existed\n", demq_str(r, "sweep"), n, c,
           n - c);
}

static int sweep_request(struct demq_ctx *ctx, const struct demq_sweep_spec *s,
                         struct demq_job_params *p, json_t *req)
{
    static const enum demq_param_id ids[3] = {DEMQ_P_MU, DEMQ_P_GAMMA, DEMQ_P_SEED};
    static const char *const fields[3] = {"mu", "gamma", "seeds"};
    for (int k = 0; k < 3; k++) {
        char label[16];
        json_t *values;
        snprintf(label, sizeof label, "--%s", fields[k]);
        int rc = parse_list(ctx, p, ids[k], s->list_label[k] ? s->list_label[k] : label,
                            s->lists[k], &values);
        if (rc)
            return rc;
        json_object_set_new(req, fields[k], values);
    }
    int rc = demq_job_opts_apply(ctx, &s->jo, p, req);
    return rc ? rc : grid_usable(ctx, p, json_object_get(req, "gamma"));
}

/* the sweep's text, from the command line and then from --file */
static int sweep_spec(struct demq_ctx *ctx, const char *file, struct demq_sweep_spec *s)
{
    int rc = file ? demq_sweep_file_load(ctx, file, s) : 0;
    if (rc)
        return rc;
    if (!s->name || !s->lists[0] || !s->lists[1] || !s->lists[2])
        return demq_usage_error(ctx, "%s%s, %s, %s and %s are required", file ? file : "",
                                file ? ": name" : "--name", file ? "mu" : "--mu",
                                file ? "gamma" : "--gamma", file ? "seeds" : "--seeds");
    if (demq_opt_name(ctx, s->name_label ? s->name_label : "--name", s->name))
        return DEMQ_RC_USAGE;
    return 0;
}

int demq_cmd_sweep(struct demq_ctx *ctx, int argc, char **argv)
{
    struct demq_sweep_spec s = {.name = NULL};
    const char *file = NULL;
    int is_dry_run = 0;
    const struct demq_opt opts[] = {{"name", DEMQ_OPT_STR, &s.name},
                                    {"mu", DEMQ_OPT_STR, &s.lists[0]},
                                    {"gamma", DEMQ_OPT_STR, &s.lists[1]},
                                    {"seeds", DEMQ_OPT_STR, &s.lists[2]},
                                    {"file", DEMQ_OPT_STR, &file},
                                    {"dry-run", DEMQ_OPT_FLAG, &is_dry_run},
                                    JOB_OPTS(s.jo),
                                    DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    struct demq_job_params p;
    demq_job_params_init(&p);
    json_t *req = NULL;
    if (!(rc = sweep_spec(ctx, file, &s))) {
        req = json_pack("{s:s}", "name", s.name);
        rc = sweep_request(ctx, &s, &p, req);
    }
    if (!rc && !is_dry_run) {
        rc = post(ctx, "/v1/sweeps", req, print_sweep); /* takes req */
        req = NULL;
    } else if (!rc) {
        rc = demq_sweep_dry_run(ctx, req, &p);
    }
    demq_job_params_release(&p);
    demq_sweep_spec_release(&s);
    json_decref(req);
    return rc;
}

/* The states ls shows: demqd's, and "starting" for a running job still jamming or loading its
 * packing (demq_shown_state). */
static const char *const shown_states[] = {"queued", "starting",  "running", "succeeded",
                                           "failed", "cancelled", "held"};
#define N_SHOWN_STATES (sizeof shown_states / sizeof shown_states[0])

/* --state as typed (any letter case): the state shown, and the one to ask demqd for */
static int state_filter(struct demq_ctx *ctx, const char *typed, const char **shown,
                        const char **query)
{
    for (size_t i = 0; i < N_SHOWN_STATES; i++)
        if (!strcasecmp(typed, shown_states[i])) {
            *shown = shown_states[i];
            *query = !strcmp(*shown, "starting") ? "running" : *shown;
            return 0;
        }
    return demq_usage_error(ctx,
                            "--state: '%s' is not a state (queued, starting, running, "
                            "succeeded, failed, cancelled, held)",
                            typed);
}

/* the jobs shown in state `shown` (a running job may be shown as starting) */
static void keep_shown(json_t *jobs, const char *shown)
{
    for (size_t i = json_array_size(jobs); i-- > 0;)
        if (strcmp(demq_shown_state(json_array_get(jobs, i)), shown))
            json_array_remove(jobs, i);
}

/* ls's options beyond the parser: numbers, the state (as shown), the columns */
static int ls_args(struct demq_ctx *ctx, struct demq_filter *f, const char *format,
                   const char **shown, struct demq_table *t)
{
    double x;
    char bad[64];
    *shown = NULL;
    demq_table_default(t);
    if ((f->mu && demq_opt_real(ctx, "--mu", f->mu, &x)) ||
        (f->gamma && demq_opt_real(ctx, "--gamma", f->gamma, &x)) ||
        (f->state && state_filter(ctx, f->state, shown, &f->state)))
        return DEMQ_RC_USAGE;
    if (f->executor && strcmp(f->executor, "local") && strcmp(f->executor, "slurm"))
        return demq_usage_error(ctx, "--executor: 'local' or 'slurm', not '%s'", f->executor);
    if (format && ctx->is_json)
        return demq_usage_error(ctx, "--format is for the table; --json prints every field");
    if (format && demq_table_parse(t, format, bad, sizeof bad))
        return demq_usage_error(ctx, "--format: '%s' is not a column (%s)", bad,
                                demq_table_names());
    return 0;
}

static void ls_print(const struct demq_ctx *ctx, json_t *jobs, const struct demq_table *t)
{
    if (ctx->is_json) {
        json_t *o = json_pack("{s:O}", "jobs", jobs);
        demq_print_json(o);
        json_decref(o);
        return;
    }
    demq_print_header(t);
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j) demq_print_row(t, j);
    if (!json_array_size(jobs))
        printf("(no jobs)\n");
}

int demq_cmd_ls(struct demq_ctx *ctx, int argc, char **argv)
{
    struct demq_filter f = {NULL, NULL, NULL, NULL, NULL};
    const char *format = NULL, *shown;
    const struct demq_opt opts[] = {{"state", DEMQ_OPT_STR, &f.state},
                                    {"format", DEMQ_OPT_STR, &format},
                                    {"sweep", DEMQ_OPT_STR, &f.sweep},
                                    {"mu", DEMQ_OPT_STR, &f.mu},
                                    {"gamma", DEMQ_OPT_STR, &f.gamma},
                                    {"executor", DEMQ_OPT_STR, &f.executor},
                                    DEMQ_OPT_END};
    char **pos;
    struct demq_table t;
    json_t *jobs;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if ((rc = ls_args(ctx, &f, format, &shown, &t)) || (rc = demq_list_jobs(ctx, &f, &jobs)))
        return rc;
    if (shown)
        keep_shown(jobs, shown);
    ls_print(ctx, jobs, &t);
    json_decref(jobs);
    return 0;
}

static const char *const sweep_cols[] = {"total",  "queued",    "running", "succeeded",
                                         "failed", "cancelled", "held"};

static void print_sweeps(json_t *sweeps)
{
    const char *name;
    json_t *c;
    printf("%-20s", "sweep");
    for (size_t k = 0; k < sizeof sweep_cols / sizeof sweep_cols[0]; k++)
        printf("  %9s", sweep_cols[k]);
    printf("\n");
    json_object_foreach(sweeps, name, c)
    {
        printf("%-20s", name);
        for (size_t k = 0; k < sizeof sweep_cols / sizeof sweep_cols[0]; k++)
            printf("  %9lld", demq_int(c, sweep_cols[k]));
        printf("\n");
    }
    if (!json_object_size(sweeps))
        printf("(no sweeps)\n");
}

int demq_cmd_sweeps(struct demq_ctx *ctx, int argc, char **argv)
{
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, NULL, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    json_t *sum;
    if ((rc = demq_api(ctx, "GET", "/v1/summary", NULL, &sum)))
        return rc;
    json_t *sweeps = json_object_get(sum, "sweeps");
    if (ctx->is_json) {
        json_t *o = json_pack("{s:O}", "sweeps", sweeps);
        demq_print_json(o);
        json_decref(o);
    } else {
        print_sweeps(sweeps);
    }
    json_decref(sum);
    return 0;
}
