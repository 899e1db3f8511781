/* daemon.c - demq daemon start | stop | status: demqd started in the background on the state
 * directory and waited for until it answers, stopped with SIGTERM and waited for until it has
 * exited, asked how it is. The queue itself is never touched here. */
#include "demq.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* $DEMQD, else demqd beside demq or in ../daemon/ (a build tree) */
static int find_demqd(char *out, size_t cap)
{
    const char *e = getenv("DEMQD");
    if (e && *e) {
        snprintf(out, cap, "%s", e);
        return access(out, X_OK);
    }
    char self[PATH_MAX];
    if (demq_self_dir(self, sizeof self))
        return -1;
    snprintf(out, cap, "%.3000s/demqd", self);
    if (!access(out, X_OK))
        return 0;
    snprintf(out, cap, "%.3000s/../daemon/demqd", self);
    return access(out, X_OK);
}

/* the child: its own session, stdin /dev/null, stdout and stderr to errpath, then demqd */
static void exec_demqd(const struct demq_ctx *ctx, const char *bin, const char *errpath,
                       const char *workers)
{
    setsid();
    int in = open("/dev/null", O_RDONLY), err = open(errpath, O_WRONLY | O_CREAT | O_APPEND, 0600);
    if (in >= 0)
        dup2(in, 0);
    if (err >= 0) {
        dup2(err, 1);
        dup2(err, 2);
    }
    const char *args[10];
    int k = 0;
    args[k++] = bin;
    args[k++] = "--state-dir";
    args[k++] = ctx->state_dir;
    if (ctx->has_own_socket) {
        args[k++] = "--socket";
        args[k++] = ctx->socket;
    }
    if (workers) {
        args[k++] = "--workers";
        args[k++] = workers;
    }
    args[k] = NULL;
    execv(bin, (char *const *)args);
    fprintf(stderr, "demq: cannot run '%s': %s\n", bin, strerror(errno));
    _exit(127);
}

/* demqd exited before it answered: its status and the last line it wrote */
static int report_early_exit(const char *errpath, int st)
{
    char last[1024] = "";
    FILE *f = fopen(errpath, "r");
    while (f && fgets(last, sizeof last, f))
        ;
    if (f)
        fclose(f);
    last[strcspn(last, "\n")] = 0;
    fprintf(stderr, "demq: demqd exited with status %d: %s\n",
            WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), last);
    return DEMQ_RC_FAILED;
}

static void print_started(const struct demq_ctx *ctx, json_t *s)
{
    if (ctx->is_json)
        demq_print_json(s);
    else
        printf("demqd started (pid %lld) on '%s', %lld workers\n", demq_int(s, "pid"),
               demq_str(s, "state_dir"), demq_int(s, "workers"));
    long long n = demq_int(s, "recovered");
    if (n && !ctx->is_json)
        printf("recovery: requeued %lld job%s that %s running under the previous daemon; %s "
               "from %s last checkpoint\n",
               n, n == 1 ? "" : "s", n == 1 ? "was" : "were", n == 1 ? "it resumes" : "they resume",
               n == 1 ? "its" : "their");
}

/* until demqd answers (30 s), or exits */
static int wait_up(struct demq_ctx *ctx, pid_t pid, const char *errpath)
{
    for (int i = 0; i < 300; i++) {
        int st;
        json_t *s;
        if (waitpid(pid, &st, WNOHANG) == pid)
            return report_early_exit(errpath, st);
        if (!demq_api_ex(ctx, "GET", "/v1/status", NULL, &s, NULL, 1)) {
            print_started(ctx, s);
            json_decref(s);
            return 0;
        }
        demq_sleep_ms(100);
    }
    fprintf(stderr, "demq: demqd (pid %d) did not answer at '%s' within 30 s; see '%s'\n", (int)pid,
            ctx->socket, errpath);
    return DEMQ_RC_NO_DAEMON;
}

int demq_daemon_start(struct demq_ctx *ctx, const char *workers)
{
    json_t *s;
    if (!demq_api_ex(ctx, "GET", "/v1/status", NULL, &s, NULL, 1)) {
        if (ctx->is_json)
            demq_print_json(s);
        else
            printf("a daemon already answers at '%s' (pid %lld)\n", ctx->socket,
                   demq_int(s, "pid"));
        json_decref(s);
        return 0;
    }
    char bin[PATH_MAX], errpath[PATH_MAX];
    if (find_demqd(bin, sizeof bin)) {
        fprintf(stderr, "demq: cannot find demqd next to demq or in ../daemon/; set $DEMQD to "
                        "its path\n");
        return DEMQ_RC_NO_DAEMON;
    }
    if (demq_mkdir_p(ctx->state_dir, 0700)) {
        fprintf(stderr, "demq: cannot create '%s': %s\n", ctx->state_dir, strerror(errno));
        return DEMQ_RC_FAILED;
    }
    if (demq_path_join(errpath, sizeof errpath, ctx->state_dir, "demqd.stderr")) {
        fprintf(stderr, "demq: the state directory's path '%s' is too long\n", ctx->state_dir);
        return DEMQ_RC_FAILED;
    }
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "demq: cannot fork: %s\n", strerror(errno));
        return DEMQ_RC_FAILED;
    }
    if (pid == 0)
        exec_demqd(ctx, bin, errpath, workers);
    return wait_up(ctx, pid, errpath);
}

/* the daemon's pid, if it runs on this host */
static int local_pid(struct demq_ctx *ctx, pid_t *pid)
{
    json_t *s;
    int rc = demq_api(ctx, "GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    *pid = (pid_t)demq_int(s, "pid");
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    if (strcmp(host, demq_str(s, "host"))) {
        fprintf(stderr, "demq: the daemon runs on host '%s', not here ('%s'); stop it there\n",
                demq_str(s, "host"), host);
        rc = DEMQ_RC_FAILED;
    }
    json_decref(s);
    return rc;
}

static int daemon_stop(struct demq_ctx *ctx)
{
    pid_t pid;
    int rc = local_pid(ctx, &pid);
    if (rc)
        return rc;
    if (pid <= 0 || kill(pid, SIGTERM)) {
        fprintf(stderr, "demq: cannot signal demqd (pid %d): %s\n", (int)pid, strerror(errno));
        return DEMQ_RC_FAILED;
    }
    /* workers checkpoint first (up to the daemon's --grace): wait while the process lives */
    for (int i = 0; i < 1200; i++) {
        if (kill(pid, 0) && errno == ESRCH) {
            if (ctx->is_json)
                printf("{\n  \"pid\": %d,\n  \"stopped\": true\n}\n", (int)pid);
            else
                printf("demqd (pid %d) stopped\n", (int)pid);
            return 0;
        }
        demq_sleep_ms(100);
    }
    fprintf(stderr,
            "demq: demqd (pid %d) is still stopping after 120 s; its workers may be "
            "checkpointing, see its demqd.log\n",
            (int)pid);
    return DEMQ_RC_FAILED;
}

/* whether Slurm answers, and why nothing is submitted if so (schema/api.md's "slurm") */
static void print_slurm(json_t *sl)
{
    if (!json_is_object(sl))
        return;
    json_t *r = json_object_get(sl, "reachable");
    printf("  slurm: %s", json_is_null(r)   ? "not polled yet"
                          : json_is_true(r) ? "answers"
                                            : "does not answer");
    if (json_is_false(r) && json_is_string(json_object_get(sl, "message")))
        printf(" (%s)", demq_str(sl, "message"));
    printf(", %lld demq jobs in it, partition %s, time limit %s\n", demq_int(sl, "in_slurm"),
           json_is_string(json_object_get(sl, "partition")) ? demq_str(sl, "partition")
                                                            : "(default)",
           json_is_string(json_object_get(sl, "time")) ? demq_str(sl, "time") : "(default)");
    if (json_is_string(json_object_get(sl, "sbatch_error")))
        printf("  sbatch failed: %s\n", demq_str(sl, "sbatch_error"));
}

static void print_status(const struct demq_ctx *ctx, json_t *s, json_t *sum)
{
    json_t *st = json_object_get(sum, "states");
    printf("demqd %s, pid %lld on %s, up %.0f s%s\n", demq_str(s, "version"), demq_int(s, "pid"),
           demq_str(s, "host"), demq_num(s, "uptime_s"),
           json_is_true(json_object_get(s, "is_stopping")) ? " (stopping)" : "");
    printf("  state dir %s\n  socket    %s (found by %s)\n  engine    %s (%s)\n",
           demq_str(s, "state_dir"), demq_str(s, "socket"), ctx->found_by, demq_str(s, "engine"),
           demq_str(s, "engine_version"));
    const char *ex = json_string_value(json_object_get(s, "executor"));
    printf("  executor %s, %s %lld, running %lld\n", ex ? ex : "local",
           ex && !strcmp(ex, "slurm") ? "jobs in Slurm at most" : "workers", demq_int(s, "workers"),
           demq_int(s, "running"));
    if (json_is_string(json_object_get(s, "jobs_root")))
        printf("  jobs root %s\n", demq_str(s, "jobs_root"));
    print_slurm(json_object_get(s, "slurm"));
    printf("  jobs: %lld total, %lld queued, %lld running, %lld succeeded, %lld failed, "
           "%lld cancelled, %lld held\n",
           demq_int(st, "total"), demq_int(st, "queued"), demq_int(st, "running"),
           demq_int(st, "succeeded"), demq_int(st, "failed"), demq_int(st, "cancelled"),
           demq_int(st, "held"));
}

static int daemon_status(struct demq_ctx *ctx)
{
    json_t *s, *sum;
    int rc = demq_api(ctx, "GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    if ((rc = demq_api(ctx, "GET", "/v1/summary", NULL, &sum))) {
        json_decref(s);
        return rc;
    }
    if (ctx->is_json) {
        json_t *o =
            json_pack("{s:O, s:O, s:s}", "status", s, "summary", sum, "found_by", ctx->found_by);
        demq_print_json(o);
        json_decref(o);
    } else {
        print_status(ctx, s, sum);
    }
    json_decref(s);
    json_decref(sum);
    return 0;
}

int demq_cmd_daemon(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *workers = NULL;
    const struct demq_opt opts[] = {{"workers", DEMQ_OPT_STR, &workers}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 1, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (n_pos != 1)
        return demq_usage_error(ctx, "give 'start', 'stop' or 'status'");
    uint64_t w;
    if (workers && demq_parse_u64(workers, &w))
        return demq_usage_error(ctx, "--workers: give a number from 0");
    if (workers && strcmp(pos[0], "start"))
        return demq_usage_error(ctx, "--workers is for 'daemon start'");
    if (!strcmp(pos[0], "start"))
        return demq_daemon_start(ctx, workers);
    if (!strcmp(pos[0], "stop"))
        return daemon_stop(ctx);
    if (!strcmp(pos[0], "status"))
        return daemon_status(ctx);
    return demq_usage_error(ctx, "unknown action '%s' (start, stop or status)", pos[0]);
}
