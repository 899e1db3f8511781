/* actions.c - cancel, hold, release, retry and priority: one POST /v1/jobs/KEY/ACTION per job
 * selected, by ids or --sweep. Each job is tried even if another failed; what the state
 * machine allows is the daemon's to decide (schema/api.md). */
#include "demq.h"

#include <string.h>

struct action {
    const char *name;
    const char *sweep;
    long long priority;
    int n_skipped, rc;
    json_t *done;
};

/* one job: printed (unless --json) and kept for the JSON reply; a 409 within a sweep is a
 * skip, counted */
static void act_on(struct demq_ctx *ctx, struct action *a, json_t *job)
{
    char path[128];
    const char *key = demq_str(job, "key");
    snprintf(path, sizeof path, "/v1/jobs/%s/%s", key, a->name);
    json_t *body =
        !strcmp(a->name, "priority") ? json_pack("{s:I}", "priority", a->priority) : NULL;
    json_t *r;
    long status;
    int rc = demq_api_ex(ctx, "POST", path, body, &r, &status, a->sweep != NULL);
    if (rc && a->sweep && status == 409) {
        a->n_skipped++;
        return;
    }
    if (rc) {
        if (a->sweep && rc == DEMQ_RC_NO_DAEMON) /* quiet above: say it once, here */
            fprintf(stderr, "demq: the daemon at '%s' stopped answering at job '%s'\n", ctx->socket,
                    key);
        else if (a->sweep)
            fprintf(stderr, "demq: %s of job '%s' failed (status %ld)\n", a->name, key, status);
        a->rc = rc;
        return;
    }
    json_t *j = json_object_get(r, "job");
    if (!ctx->is_json)
        printf("job %lld (%s): %s\n", demq_int(j, "id"), demq_str(j, "key"), demq_str(j, "state"));
    json_array_append(a->done, j);
    json_decref(r);
}

static void report(struct demq_ctx *ctx, const struct action *a)
{
    if (ctx->is_json) {
        json_t *o = json_pack("{s:s, s:O, s:i}", "action", a->name, "jobs", a->done, "skipped",
                              a->n_skipped);
        demq_print_json(o);
        json_decref(o);
    } else if (a->sweep) {
        printf("%s: %zu jobs of sweep %s, %d skipped (their state does not allow it)\n", a->name,
               json_array_size(a->done), a->sweep, a->n_skipped);
    }
}

static int do_action(struct demq_ctx *ctx, const char *name, int argc, char **argv)
{
    struct action a = {.name = name};
    const struct demq_opt opts[] = {{"sweep", DEMQ_OPT_STR, &a.sweep}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, INT_MAX, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    int first = 0;
    if (!strcmp(name, "priority")) {
        if (n_pos < 1)
            return demq_usage_error(ctx, "give the priority, then the jobs");
        if (demq_opt_priority(ctx, pos[0], &a.priority))
            return DEMQ_RC_USAGE;
        first = 1;
    }
    json_t *jobs;
    int n_missing;
    rc = demq_select_jobs(ctx, pos + first, n_pos - first, a.sweep, 1, &jobs, &n_missing);
    if (rc)
        return rc;
    a.rc = n_missing ? DEMQ_RC_FAILED : 0;
    a.done = json_array();
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j)
    {
        act_on(ctx, &a, j);
        if (a.rc == DEMQ_RC_NO_DAEMON)
            break;
    }
    report(ctx, &a);
    json_decref(a.done);
    json_decref(jobs);
    return a.rc;
}

int demq_cmd_cancel(struct demq_ctx *ctx, int argc, char **argv)
{
    return do_action(ctx, "cancel", argc, argv);
}

int demq_cmd_hold(struct demq_ctx *ctx, int argc, char **argv)
{
    return do_action(ctx, "hold", argc, argv);
}

int demq_cmd_release(struct demq_ctx *ctx, int argc, char **argv)
{
    return do_action(ctx, "release", argc, argv);
}

int demq_cmd_retry(struct demq_ctx *ctx, int argc, char **argv)
{
    return do_action(ctx, "retry", argc, argv);
}

int demq_cmd_priority(struct demq_ctx *ctx, int argc, char **argv)
{
    return do_action(ctx, "priority", argc, argv);
}
