/* logs.c - an attempt's log (the engine's stderr), read from the daemon's state directory: this
 * machine only. --follow reads on while the attempt runs. The daemon is asked only which
 * attempt and where. */
#include "demq.h"

#include <errno.h>
#include <string.h>

static void copy_out(FILE *f)
{
    char line[8192];
    size_t m;
    while ((m = fread(line, 1, sizeof line, f)) > 0)
        fwrite(line, 1, m, stdout);
    fflush(stdout);
}

/* 1 while attempt n of the job is the one running */
static int is_live(struct demq_ctx *ctx, const char *key, long long n, int *rc)
{
    char path[64];
    json_t *r;
    snprintf(path, sizeof path, "/v1/jobs/%s", key);
    if ((*rc = demq_api(ctx, "GET", path, NULL, &r)))
        return 0;
    json_t *j = json_object_get(r, "job");
    int is = !strcmp(demq_str(j, "state"), "running") && demq_int(j, "attempts") == n;
    json_decref(r);
    return is;
}

static int print_log(struct demq_ctx *ctx, const char *path, const char *key, long long n,
                     int is_follow)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr,
                "demq: cannot open '%s': %s (the log is read from the daemon's state "
                "directory, on its machine)\n",
                path, strerror(errno));
        return DEMQ_RC_FAILED;
    }
    int rc = 0;
    for (;;) {
        copy_out(f);
        if (!is_follow)
            break;
        /* follow until the attempt has ended: the job left running, or a newer attempt began */
        if (!is_live(ctx, key, n, &rc)) {
            if (!rc)
                copy_out(f);
            break;
        }
        clearerr(f);
        demq_sleep_ms(500);
    }
    fclose(f);
    return rc;
}

int demq_cmd_logs(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *attempt = NULL;
    int is_follow = 0;
    const struct demq_opt opts[] = {
        {"attempt", DEMQ_OPT_STR, &attempt}, {"follow", DEMQ_OPT_FLAG, &is_follow}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 1, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (n_pos != 1)
        return demq_usage_error(ctx, "which job? give one id or key");
    uint64_t u = 0;
    if (attempt && (demq_parse_u64(attempt, &u) || u < 1 || u > (uint64_t)LLONG_MAX))
        return demq_usage_error(ctx, "--attempt: give a number from 1");
    long long n = (long long)u;
    json_t *j;
    if ((rc = demq_get_job(ctx, pos[0], &j)))
        return rc;
    char key[DEMQ_KEY_LEN + 1];
    snprintf(key, sizeof key, "%s", demq_str(j, "key"));
    if (!n)
        n = demq_int(j, "attempts");
    json_decref(j);
    if (n < 1) {
        fprintf(stderr, "demq: job %s has not started yet: no log\n", key);
        return DEMQ_RC_FAILED;
    }
    char dir[PATH_MAX], jdir[PATH_MAX], name[64], path[PATH_MAX];
    if ((rc = demq_daemon_state_dir(ctx, dir, sizeof dir)) ||
        (rc = demq_job_dir(jdir, sizeof jdir, dir, key)))
        return rc;
    if (demq_attempt_log_name(name, sizeof name, n) ||
        demq_path_join(path, sizeof path, jdir, name)) {
        fprintf(stderr, "demq: the path of job %s's log is too long\n", key);
        return DEMQ_RC_FAILED;
    }
    return print_log(ctx, path, key, n, is_follow);
}
