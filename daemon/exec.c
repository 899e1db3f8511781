/* exec.c - the local executor (struct demqd_executor): up to --workers `demq-engine run`
 * processes, their progress pipes, logs and exits. It asks db.c what to run and tells it how
 * each attempt ended; it does not decide job states, and knows no other executor.
 *
 * Handle lifetimes. A struct demqd_worker owns three handles: the process, the progress pipe
 * (the child's fd 3) and the kill timer. All three are initialised before uv_spawn, so every
 * path closes all three, and the struct is freed in the close callback of the last one. An
 * attempt is complete when the process has exited (exit callback) AND the pipe has reached EOF
 * (the last progress line is read): only then is the end recorded and the slot given back. The
 * process handle is closed in its exit callback, never before.
 *
 * Workers die with the daemon: the child is `demqd --exec-worker PPID -- ENGINE run ...`,
 * which sets PR_SET_PDEATHSIG(SIGKILL), checks that its parent is still PPID (the daemon may
 * have died before the prctl) and execs the engine. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "demqd.h"
#include "fault.h"

#define LINE_MAX_BYTES 65536

struct demqd_worker {
    struct demqd *d;
    struct demqd_worker *next;
    uv_process_t proc;
    uv_pipe_t progress;
    uv_timer_t kill_timer;
    long long job_id, attempt_id;
    int attempt_n;
    char key[DEMQ_KEY_LEN + 1];
    int log_fd;
    int n_open;
    int has_proc, has_exited, has_eof, is_stopping, is_line_overflow;
    int64_t exit_status;
    int term_signal;
    size_t n_line;
    char line[LINE_MAX_BYTES];
};

int demqd_exec_worker_main(int argc, char **argv)
{
    if (argc < 5 || strcmp(argv[3], "--")) {
        fprintf(stderr, "usage: demqd --exec-worker PPID -- PROGRAM [ARG...]\n");
        return 64;
    }
    pid_t parent = (pid_t)strtol(argv[2], NULL, 10);
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) {
        fprintf(stderr, "demqd --exec-worker: prctl: %s\n", strerror(errno));
        return 71;
    }
    if (getppid() != parent)
        return 70; /* the daemon died before the prctl: do not run unsupervised */
    execv(argv[4], argv + 4);
    fprintf(stderr, "demqd --exec-worker: cannot run '%s': %s\n", argv[4], strerror(errno));
    return 71;
}

static void worker_closed(uv_handle_t *h)
{
    struct demqd_worker *w = h->data;
    if (--w->n_open == 0) {
        if (w->log_fd >= 0)
            close(w->log_fd);
        free(w);
    }
}

static void close_handle(uv_handle_t *h)
{
    if (!uv_is_closing(h))
        uv_close(h, worker_closed);
}

static void unlink_worker(struct demqd *d, struct demqd_worker *w)
{
    for (struct demqd_worker **p = &d->workers; *p; p = &(*p)->next)
        if (*p == w) {
            *p = w->next;
            d->n_workers--;
            return;
        }
}

static void local_schedule(struct demqd *d);

static void complete(struct demqd_worker *w, const char *hint)
{
    struct demqd *d = w->d;
    int status = w->has_exited ? (int)w->exit_status : -1;
    const struct demqd_resume now = demqd_jobdir_resume_of(d, w->key);
    int rc = demqd_db_finish(d, w->job_id, w->attempt_id, status, w->term_signal, hint, &now);
    if (rc)
        demqd_log(d, "cannot record the end of job %s attempt %d: %s", w->key, w->attempt_n,
                  d->errmsg);
    else
        demqd_log(d, "job %s attempt %d ended: exit %d signal %d", w->key, w->attempt_n, status,
                  w->term_signal);
    unlink_worker(d, w);
    uv_timer_stop(&w->kill_timer);
    close_handle((uv_handle_t *)&w->kill_timer);
    close_handle((uv_handle_t *)&w->progress);
    if (w->has_proc) /* uv_spawn was called (it initialises the handle even when it fails) */
        close_handle((uv_handle_t *)&w->proc);
    if (d->is_stopping) {
        if (d->n_workers == 0)
            d->on_drained(d);
    } else {
        local_schedule(d);
    }
}

static void on_exit_cb(uv_process_t *p, int64_t exit_status, int term_signal)
{
    struct demqd_worker *w = p->data;
    w->has_exited = 1;
    w->exit_status = exit_status;
    w->term_signal = term_signal;
    close_handle((uv_handle_t *)p);
    if (w->has_eof)
        complete(w, NULL);
}

static void on_line(struct demqd_worker *w)
{
    w->line[w->n_line] = 0;
    json_t *j = json_loads(w->line, 0, NULL);
    if (json_is_object(j)) {
        char *s = json_dumps(j, JSON_COMPACT | JSON_SORT_KEYS);
        if (s && demqd_db_progress(w->d, w->job_id, s))
            demqd_log(w->d, "job %s: cannot record progress: %s", w->key, w->d->errmsg);
        free(s);
    }
    json_decref(j);
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct demqd_worker *w = h->data;
    (void)suggested;
    if (w->n_line >= LINE_MAX_BYTES - 1) { /* an overlong line is dropped */
        w->n_line = 0;
        w->is_line_overflow = 1;
    }
    *buf = uv_buf_init(w->line + w->n_line, (unsigned)(LINE_MAX_BYTES - 1 - w->n_line));
}

static void on_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct demqd_worker *w = s->data;
    (void)buf;
    if (nread < 0) {
        uv_read_stop(s);
        w->has_eof = 1;
        if (w->has_exited)
            complete(w, NULL);
        return;
    }
    w->n_line += (size_t)nread;
    char *nl;
    while ((nl = memchr(w->line, '\n', w->n_line))) {
        size_t len = (size_t)(nl - w->line);
        if (!w->is_line_overflow) {
            size_t rest = w->n_line - len - 1;
            w->n_line = len;
            on_line(w);
            memmove(w->line, nl + 1, rest);
            w->n_line = rest;
        } else {
            memmove(w->line, nl + 1, w->n_line - len - 1);
            w->n_line -= len + 1;
            w->is_line_overflow = 0;
        }
    }
}

static int spawn(struct demqd *d, struct demqd_worker *w, const struct demqd_claim *c,
                 const char *dir)
{
    struct demqd_args a;
    demqd_args_init(&a);
    demqd_arg(&a, d->cfg.self_exe);
    demqd_arg(&a, "--exec-worker");
    demqd_argf(&a, "%ld", (long)getpid());
    demqd_arg(&a, "--");
    demqd_arg(&a, d->cfg.engine);
    demqd_arg(&a, "run");
    demqd_arg(&a, "--job-dir");
    demqd_arg(&a, dir);
    demqd_args_job(d, &a, c);
    demqd_arg(&a, "--progress-fd");
    demqd_argf(&a, "%d", DEMQ_PROGRESS_FD);
    if (a.is_full) {
        snprintf(d->errmsg, sizeof d->errmsg, "the engine's command line is too long");
        return -E2BIG;
    }
    uv_stdio_container_t stdio[4] = {
        {.flags = UV_IGNORE},
        {.flags = UV_INHERIT_FD, .data.fd = w->log_fd},
        {.flags = UV_INHERIT_FD, .data.fd = w->log_fd},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&w->progress}};
    uv_process_options_t opt = {.exit_cb = on_exit_cb,
                                .file = a.argv[0],
                                .args = a.argv,
                                .cwd = dir,
                                .stdio_count = 4,
                                .stdio = stdio};
    /* the fault point makes uv_spawn itself fail, as a missing or unexecutable program would */
    if (DEMQ_FAULT_POINT("exec.spawn"))
        opt.file = "/nonexistent/demqd-fault-point";
    w->has_proc = 1;
    w->n_open++;
    int rc = uv_spawn(d->loop, &w->proc, &opt);
    if (rc) {
        snprintf(d->errmsg, sizeof d->errmsg, "cannot start '%s': %s", opt.file, uv_strerror(rc));
        return rc;
    }
    rc = uv_read_start((uv_stream_t *)&w->progress, on_alloc, on_read);
    if (rc) { /* the process runs: end it, and let its exit callback record the attempt */
        demqd_log(d, "job %s: cannot read progress: %s: stopping the worker", c->key,
                  uv_strerror(rc));
        w->has_eof = 1;
        uv_process_kill(&w->proc, SIGKILL);
    }
    return 0;
}

static void start_worker(struct demqd *d, const struct demqd_claim *c)
{
    struct demqd_worker *w = calloc(1, sizeof *w);
    if (!w) {
        demqd_db_finish(d, c->job_id, c->attempt_id, -1, 0, "spawn-error", NULL);
        return;
    }
    w->d = d;
    w->job_id = c->job_id;
    w->attempt_id = c->attempt_id;
    w->attempt_n = c->attempt_n;
    memcpy(w->key, c->key, sizeof w->key);
    w->log_fd = -1;
    uv_pipe_init(d->loop, &w->progress, 0);
    uv_timer_init(d->loop, &w->kill_timer);
    w->proc.data = w->progress.data = w->kill_timer.data = w;
    w->n_open = 2; /* the pipe and the timer; the process handle once uv_spawn is called */
    w->next = d->workers;
    d->workers = w;
    d->n_workers++;
    char dir[PATH_MAX];
    int rc = demqd_jobdir_make(d, c->key, c->attempt_n, dir, sizeof dir);
    if (rc >= 0) {
        w->log_fd = rc;
        rc = spawn(d, w, c, dir);
    }
    if (rc) {
        demqd_log(d, "job %s attempt %d: %s", c->key, c->attempt_n, d->errmsg);
        /* uv_spawn needs uv_close even when it fails; it then never calls exit_cb */
        w->has_eof = 1;
        complete(w, "spawn-error");
        return;
    }
    struct demqd_resume from = demqd_jobdir_resume_point(dir);
    if (demqd_db_attempt_started(d, c->attempt_id, w->proc.pid, from))
        demqd_log(d, "job %s: cannot record pid: %s", c->key, d->errmsg);
    demqd_log(d, "job %s attempt %d started: pid %d%s", c->key, c->attempt_n, w->proc.pid,
              from.step >= 0       ? " (resuming)"
              : from.jam_step >= 0 ? " (resuming the jam)"
                                   : "");
}

static void on_sched_timer(uv_timer_t *t)
{
    local_schedule(t->data);
}

static void local_schedule(struct demqd *d)
{
    if (d->is_stopping)
        return;
    while (d->n_workers < d->cfg.workers) {
        struct demqd_claim c = {.executor = "local"};
        int rc = demqd_db_claim(d, &c);
        if (rc == -ENOENT)
            break;
        if (rc) {
            demqd_log(d, "cannot claim a job: %s", d->errmsg);
            uv_timer_start(&d->sched_timer, on_sched_timer, 1000, 0);
            return;
        }
        start_worker(d, &c);
        demqd_claim_release(&c);
    }
    /* With a worker free, wake up when the next job in backoff becomes eligible. Its time may
     * have passed since the claim above looked (then in 1 ms): a timer armed only for future
     * times would leave such a job queued until something else happened. With every worker
     * busy, the next one to finish schedules again. */
    double next = d->n_workers < d->cfg.workers ? demqd_db_next_eligible(d) : 0;
    if (next > 0) {
        double ms = (next - demqd_now()) * 1000.0 + 1.0;
        uv_timer_start(&d->sched_timer, on_sched_timer, ms < 1 ? 1 : (uint64_t)ms, 0);
    }
}

static void on_kill_timer(uv_timer_t *t)
{
    struct demqd_worker *w = t->data;
    if (!w->has_exited) {
        demqd_log(w->d, "job %s: no exit %g s after SIGTERM: SIGKILL", w->key, w->d->cfg.grace_s);
        uv_process_kill(&w->proc, SIGKILL);
    }
}

static void stop_worker(struct demqd_worker *w)
{
    if (w->is_stopping || w->has_exited)
        return;
    w->is_stopping = 1;
    uv_process_kill(&w->proc, SIGTERM);
    uv_timer_start(&w->kill_timer, on_kill_timer, (uint64_t)(w->d->cfg.grace_s * 1000.0), 0);
}

static void local_stop_job(struct demqd *d, const char *key)
{
    for (struct demqd_worker *w = d->workers; w; w = w->next)
        if (!strcmp(w->key, key))
            stop_worker(w);
}

/* The daemon stops: every worker checkpoints (SIGTERM, exit 75: its job returns to queued);
 * forced (a second signal), they are killed at once. on_drained when the last one is gone. */
static void local_drain(struct demqd *d, int is_forced)
{
    uv_timer_stop(&d->sched_timer);
    if (d->n_workers == 0) {
        d->on_drained(d);
        return;
    }
    for (struct demqd_worker *w = d->workers; w; w = w->next)
        if (is_forced && !w->has_exited)
            uv_process_kill(&w->proc, SIGKILL);
        else if (!is_forced)
            stop_worker(w);
}

static int local_n_running(struct demqd *d)
{
    return d->n_workers;
}

static void count_open(void *arg, const struct demqd_open_attempt *a)
{
    (void)a;
    ++*(int *)arg;
}

/* Attempts that run in Slurm cannot be followed by this executor: refuse to start rather than
 * lose track of them (or run a second engine beside them). Local workers of a previous daemon
 * were stopped and their jobs requeued before (recover.c). */
static int local_adopt(struct demqd *d)
{
    int n_slurm = 0, rc = demqd_db_open_attempts(d, "slurm", count_open, &n_slurm);
    if (rc < 0)
        return rc;
    if (n_slurm > 0) {
        snprintf(d->errmsg, sizeof d->errmsg,
                 "%d job(s) have attempts in Slurm that a previous daemon submitted: start "
                 "demqd with --executor slurm to adopt them",
                 n_slurm);
        return -EBUSY;
    }
    return 0;
}

static void local_status(struct demqd *d, json_t *status)
{
    (void)d;
    (void)status;
}

static void local_annotate_job(struct demqd *d, json_t *job)
{
    (void)d;
    (void)job;
}

const struct demqd_executor demqd_local_executor = {.name = "local",
                                                    .adopt = local_adopt,
                                                    .schedule = local_schedule,
                                                    .stop_job = local_stop_job,
                                                    .drain = local_drain,
                                                    .n_running = local_n_running,
                                                    .status = local_status,
                                                    .annotate_job = local_annotate_job};
