/* rm.c - demq rm: finished jobs (succeeded, failed, cancelled), or a sweep's, leave the queue
 * (DELETE /v1/jobs/KEY, DELETE /v1/sweeps/NAME); their directories stay unless --purge asks
 * demqd to delete them. Each job is tried even if another failed. */
#include "demq.h"

#include <string.h>

struct removal {
    int is_purge, rc;
    json_t *removed; /* the jobs removed, for --json */
};

static void remove_job(struct demq_ctx *ctx, struct removal *m, json_t *job, const char *dir)
{
    char path[128], jdir[PATH_MAX];
    const char *key = demq_str(job, "key");
    snprintf(path, sizeof path, "/v1/jobs/%s%s", key, m->is_purge ? "?purge=1" : "");
    json_t *r;
    int rc = demq_api(ctx, "DELETE", path, NULL, &r);
    if (rc) {
        m->rc = rc;
        return;
    }
    if (!ctx->is_json && !demq_job_dir(jdir, sizeof jdir, dir, key))
        printf("removed job %lld (%s); %s %s\n", demq_int(job, "id"), key,
               m->is_purge ? "deleted" : "kept", jdir);
    json_array_append(m->removed, json_object_get(r, "removed"));
    json_decref(r);
}

static int remove_jobs(struct demq_ctx *ctx, struct removal *m, json_t *jobs)
{
    char dir[PATH_MAX];
    int rc = demq_daemon_state_dir(ctx, dir, sizeof dir);
    if (rc)
        return rc;
    size_t i;
    json_t *j;
    m->removed = json_array();
    json_array_foreach(jobs, i, j)
    {
        remove_job(ctx, m, j, dir);
        if (m->rc == DEMQ_RC_NO_DAEMON)
            break;
    }
    if (ctx->is_json) {
        json_t *o = json_pack("{s:O, s:b}", "removed", m->removed, "purged", m->is_purge);
        demq_print_json(o);
        json_decref(o);
    }
    json_decref(m->removed);
    return m->rc;
}

static void print_sweep_removal(const char *name, json_t *r, int is_purge)
{
    printf("sweep %s: %zu jobs removed, their directories %s; %lld left in other sweeps, "
           "%lld not finished\n",
           name, json_array_size(json_object_get(r, "removed")), is_purge ? "deleted" : "kept",
           demq_int(r, "unlinked"), demq_int(r, "skipped"));
}

static int remove_sweep(struct demq_ctx *ctx, const char *name, int is_purge)
{
    char path[200]; /* a valid name needs no escaping */
    snprintf(path, sizeof path, "/v1/sweeps/%s%s", name, is_purge ? "?purge=1" : "");
    json_t *r;
    int rc = demq_api(ctx, "DELETE", path, NULL, &r);
    if (rc)
        return rc;
    if (ctx->is_json)
        demq_print_json(r);
    else
        print_sweep_removal(name, r, is_purge);
    if (demq_int(r, "skipped")) {
        fprintf(stderr,
                "demq: sweep '%s' stays with %lld jobs that have not finished; cancel them "
                "first ('demq cancel --sweep %s')\n",
                name, demq_int(r, "skipped"), name);
        rc = DEMQ_RC_FAILED;
    }
    json_decref(r);
    return rc;
}

int demq_cmd_rm(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *sweep = NULL;
    struct removal m = {.rc = 0};
    const struct demq_opt opts[] = {
        {"sweep", DEMQ_OPT_STR, &sweep}, {"purge", DEMQ_OPT_FLAG, &m.is_purge}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, INT_MAX, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (sweep && !n_pos)
        return demq_opt_name(ctx, "--sweep", sweep) ? DEMQ_RC_USAGE
                                                    : remove_sweep(ctx, sweep, m.is_purge);
    json_t *jobs;
    int n_missing;
    if ((rc = demq_select_jobs(ctx, pos, n_pos, sweep, 1, &jobs, &n_missing)))
        return rc;
    m.rc = n_missing ? DEMQ_RC_FAILED : 0;
    rc = remove_jobs(ctx, &m, jobs);
    json_decref(jobs);
    return rc;
}
