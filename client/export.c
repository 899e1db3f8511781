/* export.c - demq export: one row per job, its parameters and state from the API and, for a
 * finished job, the final observables of its result.json (read from the state directory when
 * it is on this machine), as CSV or JSON. Per-cycle observables stay in the trajectories. */
#include "demq.h"

#include <string.h>

static const char *const job_cols[] = {
    "id", "key", "state", "mu", "gamma", "seed", "n", "pressure", "inertial_number", "attempts"};
/* of result.json; "cycles" is exported as "cycles_done" */
static const char *const res_cols[] = {"cycles", "steps", "phi", "pressure_cycle_mean",
                                       "z",      "wall_s"};
#define N_JOB_COLS (sizeof job_cols / sizeof job_cols[0])
#define N_RES_COLS (sizeof res_cols / sizeof res_cols[0])

/* the job's result.json, when the state directory is on this machine (else NULL) */
static json_t *read_result(const char *jdir)
{
    char path[PATH_MAX];
    if (demq_path_join(path, sizeof path, jdir, DEMQ_JOB_RESULT))
        return NULL;
    return json_load_file(path, 0, NULL);
}

static int export_row(json_t *j, const char *dir, json_t *rows)
{
    char jdir[PATH_MAX];
    if (demq_job_dir(jdir, sizeof jdir, dir, demq_str(j, "key")))
        return DEMQ_RC_FAILED;
    json_t *row = json_object();
    for (size_t c = 0; c < N_JOB_COLS; c++)
        json_object_set(row, job_cols[c], json_object_get(j, job_cols[c]));
    json_t *res = read_result(jdir);
    for (size_t c = 0; c < N_RES_COLS; c++) {
        json_t *v = json_object_get(res, res_cols[c]);
        json_object_set(row, c == 0 ? "cycles_done" : res_cols[c], v ? v : json_null());
    }
    json_object_set_new(row, "dir", json_string(jdir));
    json_decref(res);
    json_array_append_new(rows, row);
    return 0;
}

static void csv_value(FILE *f, json_t *v)
{
    if (json_is_integer(v))
        fprintf(f, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        demq_fprint_real(f, json_real_value(v));
    else if (json_is_string(v))
        fprintf(f, "%s", json_string_value(v)); /* keys, states, paths: no commas in them */
}

static void write_csv(FILE *f, json_t *rows)
{
    const char *names[N_JOB_COLS + N_RES_COLS + 1];
    size_t n = 0;
    for (size_t c = 0; c < N_JOB_COLS; c++)
        names[n++] = job_cols[c];
    names[n++] = "cycles_done";
    for (size_t c = 1; c < N_RES_COLS; c++)
        names[n++] = res_cols[c];
    names[n++] = "dir";
    for (size_t c = 0; c < n; c++)
        fprintf(f, "%s%s", c ? "," : "", names[c]);
    fprintf(f, "\n");
    size_t i;
    json_t *j;
    json_array_foreach(rows, i, j)
    {
        for (size_t c = 0; c < n; c++) {
            if (c)
                fprintf(f, ",");
            csv_value(f, json_object_get(j, names[c]));
        }
        fprintf(f, "\n");
    }
}

int demq_export_jobs(struct demq_ctx *ctx, FILE *f, const char *sweep, const char *fmt)
{
    const struct demq_filter filter = {.sweep = sweep};
    json_t *jobs;
    int rc = demq_list_jobs(ctx, &filter, &jobs);
    if (rc)
        return rc;
    char dir[PATH_MAX];
    json_t *rows = json_array(), *j;
    size_t i;
    rc = demq_daemon_state_dir(ctx, dir, sizeof dir);
    json_array_foreach(jobs, i, j)
    {
        if (!rc)
            rc = export_row(j, dir, rows);
    }
    json_decref(jobs);
    if (!rc && !strcmp(fmt, "json")) {
        json_t *o = json_pack("{s:O}", "jobs", rows);
        json_dumpf(o, f, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
        fprintf(f, "\n");
        json_decref(o);
    } else if (!rc) {
        write_csv(f, rows);
    }
    json_decref(rows);
    return rc;
}

int demq_cmd_export(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *sweep = NULL, *format = NULL;
    const struct demq_opt opts[] = {
        {"sweep", DEMQ_OPT_STR, &sweep}, {"format", DEMQ_OPT_STR, &format}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (format && ctx->is_json && strcmp(format, "json"))
        return demq_usage_error(ctx, "--json and --format %s: give one of them", format);
    const char *fmt = format ? format : ctx->is_json ? "json" : "csv";
    if (strcmp(fmt, "csv") && strcmp(fmt, "json"))
        return demq_usage_error(ctx, "--format: 'csv' or 'json', not '%s'", fmt);
    return demq_export_jobs(ctx, stdout, sweep, fmt);
}
