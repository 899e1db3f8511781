/* exec.c - the local executor: up to --workers `demq-engine run` processes, their progress
 * pipes, logs and exits. It asks db.c what to run and tells it how each attempt ended; it does
 * not decide job states.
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

static void complete(struct demqd_worker *w, const char *hint)
{
    struct demqd *d = w->d;
    int status = w->has_exited ? (int)w->exit_status : -1;
    int rc = demqd_db_finish(d, w->job_id, w->attempt_id, status, w->term_signal, hint);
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
        demqd_exec_schedule(d);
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

/* The step of the newest checkpoint on disk (ckpt-<step>.h5), -1 if none. */
static long long newest_checkpoint(const char *job_dir)
{
    char path[PATH_MAX];
    DIR *dir =
        demq_path_join(path, sizeof path, job_dir, DEMQ_JOB_CHECKPOINTS) ? NULL : opendir(path);
    long long best = -1;
    struct dirent *e;
    while (dir && (e = readdir(dir))) {
        uint64_t step;
        if (demq_checkpoint_step(e->d_name, &step) && (long long)step > best)
            best = (long long)step;
    }
    if (dir)
        closedir(dir);
    return best;
}

static int too_long(struct demqd *d, const char *what)
{
    snprintf(d->errmsg, sizeof d->errmsg, "the path of %s is too long", what);
    return -ENAMETOOLONG;
}

/* openat(at, name) as a directory that is not a symlink, made first if missing (0755) */
static int open_subdir(struct demqd *d, int at, const char *name, const char *path)
{
    int err = DEMQ_FAULT_POINT("exec.mkdir");
    if (!err && mkdirat(at, name, 0755) && errno != EEXIST)
        err = errno;
    int fd = err ? -1 : openat(at, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
        err = err ? err : errno;
        snprintf(d->errmsg, sizeof d->errmsg, "cannot create '%.300s'%s: %s", path,
                 err == ELOOP || err == ENOTDIR ? " (not a directory, or a symlink)" : "",
                 strerror(err));
        return -err;
    }
    return fd;
}

/* jobs/KEY/ and jobs/KEY/attempts/, made and opened from the state directory down without
 * following a symlink anywhere (a job directory swapped for a link elsewhere is refused), and
 * the attempt's log opened in it: the log's descriptor, or -errno. dir gets the job
 * directory's path (for the worker's --job-dir). */
static int make_dirs(struct demqd *d, const char *key, int attempt_n, char *dir, size_t n_dir)
{
    char jobs[PATH_MAX], name[64];
    if (demq_path_join(jobs, sizeof jobs, d->cfg.state_dir, "jobs") ||
        demq_path_join(dir, n_dir, jobs, key) ||
        demq_attempt_log_name(name, sizeof name, attempt_n))
        return too_long(d, "a job directory");
    int jfd = open_subdir(d, AT_FDCWD, "jobs", jobs); /* the daemon runs in the state dir */
    int kfd = jfd < 0 ? jfd : open_subdir(d, jfd, key, dir);
    int afd = kfd < 0 ? kfd : open_subdir(d, kfd, DEMQ_JOB_ATTEMPTS, dir);
    int fd = afd;
    if (afd >= 0) {
        fd = openat(afd, strchr(name, '/') + 1,
                    O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
        if (fd < 0) {
            fd = -errno;
            snprintf(d->errmsg, sizeof d->errmsg, "cannot open '%.300s/%s': %s", dir, name,
                     strerror(errno));
        }
    }
    if (afd >= 0)
        close(afd);
    if (kfd >= 0)
        close(kfd);
    if (jfd >= 0)
        close(jfd);
    return fd;
}

/* name under dirfd and everything in it; a symlink is removed, never followed */
static int remove_tree(int dirfd, const char *name, int depth)
{
    if (!unlinkat(dirfd, name, 0) || errno == ENOENT)
        return 0;
    if ((errno != EISDIR && errno != EPERM) || depth > 32)
        return -errno;
    int fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    DIR *dir = fd < 0 ? NULL : fdopendir(fd);
    if (!dir) {
        int err = -errno;
        if (fd >= 0)
            close(fd);
        return err;
    }
    int rc = 0;
    for (struct dirent *e; !rc && (e = readdir(dir));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            rc = remove_tree(fd, e->d_name, depth + 1);
    closedir(dir);
    return rc ? rc : unlinkat(dirfd, name, AT_REMOVEDIR) ? -errno : 0;
}

int demqd_exec_purge(struct demqd *d, const char *key)
{
    char jobs[PATH_MAX], trash[DEMQ_KEY_LEN + 16];
    if (demq_path_join(jobs, sizeof jobs, d->cfg.state_dir, "jobs"))
        return too_long(d, "the jobs directory");
    snprintf(trash, sizeof trash, ".purge-%s", key);
    /* as make_dirs: from the state directory, where the daemon runs, never through a link */
    int jfd = open("jobs", O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC), rc = 0;
    if (jfd < 0)
        rc = errno == ENOENT ? 1 : -errno;
    if (!rc)
        rc = remove_tree(jfd, trash, 0); /* left by a purge that failed half-way */
    if (!rc && renameat(jfd, key, jfd, trash))
        rc = errno == ENOENT ? 1 : -errno;
    if (!rc)
        rc = remove_tree(jfd, trash, 0);
    if (jfd >= 0)
        close(jfd);
    if (rc < 0)
        snprintf(d->errmsg, sizeof d->errmsg, "cannot delete '%.300s/%s': %s", jobs, key,
                 strerror(-rc));
    return rc < 0 ? rc : 0;
}

#define N_ARGS 40
struct argv_buf {
    char *argv[N_ARGS];
    int n;
    char store[N_ARGS][64];
};

static void arg(struct argv_buf *a, const char *s)
{
    if (a->n < N_ARGS - 1)
        a->argv[a->n++] = (char *)s;
    a->argv[a->n] = NULL;
}

static void arg_real(struct argv_buf *a, const char *opt, double x)
{
    arg(a, opt);
    snprintf(a->store[a->n], 64, "%.17g", x);
    arg(a, a->store[a->n]);
}

static void arg_uint(struct argv_buf *a, const char *opt, unsigned long long u)
{
    arg(a, opt);
    snprintf(a->store[a->n], 64, "%llu", u);
    arg(a, a->store[a->n]);
}

/* The whole parameter set goes on every attempt's command line: the engine checks it against
 * params.json when it resumes (65 on a conflict), so a job directory can never silently run
 * different parameters. Reals are printed with 17 digits: the engine reads the same doubles. */
static void build_argv(struct demqd *d, const struct demqd_claim *c, const char *dir, char *ppid,
                       struct argv_buf *a)
{
    a->n = 0;
    arg(a, d->cfg.self_exe);
    arg(a, "--exec-worker");
    arg(a, ppid);
    arg(a, "--");
    arg(a, d->cfg.engine);
    arg(a, "run");
    arg(a, "--job-dir");
    arg(a, dir);
    arg_real(a, "--mu", c->p.mu);
    arg_real(a, "--gamma", c->p.gamma);
    arg_uint(a, "--seed", c->p.seed);
    arg_uint(a, "--n", c->p.n);
    arg_real(a, "--pressure", c->p.pressure);
    arg_real(a, "--inertial-number", c->p.inertial_number);
    if (c->p.cycles)
        arg_uint(a, "--cycles", c->p.cycles);
    else
        arg_real(a, "--strain", c->p.strain);
    if (c->p.hires_text) {
        arg(a, "--hires-cycles");
        arg(a, c->p.hires_text);
    }
    if (c->p.packing) {
        arg(a, "--packing");
        arg(a, c->p.packing);
    }
    arg(a, "--progress-fd");
    snprintf(a->store[a->n], 64, "%d", DEMQ_PROGRESS_FD);
    arg(a, a->store[a->n]);
    arg_real(a, "--progress-interval", d->cfg.progress_interval_s);
    if (d->cfg.checkpoint_min_wall_s >= 0)
        arg_real(a, "--checkpoint-min-wall", d->cfg.checkpoint_min_wall_s);
}

static int spawn(struct demqd *d, struct demqd_worker *w, const struct demqd_claim *c,
                 const char *dir)
{
    char ppid[32];
    snprintf(ppid, sizeof ppid, "%ld", (long)getpid());
    struct argv_buf a;
    build_argv(d, c, dir, ppid, &a);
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
        demqd_db_finish(d, c->job_id, c->attempt_id, -1, 0, "spawn-error");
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
    int rc = make_dirs(d, c->key, c->attempt_n, dir, sizeof dir);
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
    long long from = newest_checkpoint(dir);
    if (demqd_db_attempt_started(d, c->attempt_id, w->proc.pid, from))
        demqd_log(d, "job %s: cannot record pid: %s", c->key, d->errmsg);
    demqd_log(d, "job %s attempt %d started: pid %d%s", c->key, c->attempt_n, w->proc.pid,
              from >= 0 ? " (resuming)" : "");
}

static void on_sched_timer(uv_timer_t *t)
{
    demqd_exec_schedule(t->data);
}

void demqd_exec_schedule(struct demqd *d)
{
    if (d->is_stopping)
        return;
    while (d->n_workers < d->cfg.workers) {
        struct demqd_claim c;
        int rc = demqd_db_claim(d, &c, -1);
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

void demqd_exec_stop(struct demqd *d, const char *key)
{
    for (struct demqd_worker *w = d->workers; w; w = w->next)
        if (!strcmp(w->key, key))
            stop_worker(w);
}

void demqd_exec_stop_all(struct demqd *d)
{
    for (struct demqd_worker *w = d->workers; w; w = w->next)
        stop_worker(w);
}

void demqd_exec_kill_all(struct demqd *d)
{
    for (struct demqd_worker *w = d->workers; w; w = w->next)
        if (!w->has_exited)
            uv_process_kill(&w->proc, SIGKILL);
}

/* /proc/PID/NAME into buf (NUL-terminated); its length, or -1 if it cannot be read. */
static long read_proc(long long pid, const char *name, char *buf, size_t cap)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%lld/%s", pid, name);
    FILE *f = fopen(path, "re");
    if (!f)
        return -1;
    size_t n = fread(buf, 1, cap - 1, f);
    fclose(f);
    buf[n] = 0;
    return (long)n;
}

/* Alive and not a zombie, read from /proc/PID/stat. */
static int is_alive(long long pid)
{
    char buf[512];
    if (read_proc(pid, "stat", buf, sizeof buf) < 0)
        return 0;
    char *paren = strrchr(buf, ')');
    return paren && paren[1] == ' ' && paren[2] != 'Z' && paren[2] != 'X';
}

/* Is PID a worker of job KEY (its command line names the job directory)? Guards against a pid
 * reused by an unrelated process since the previous daemon died. */
static int is_our_worker(long long pid, const char *key)
{
    char buf[8192];
    const long r = read_proc(pid, "cmdline", buf, sizeof buf);
    if (r < 0)
        return 0;
    const size_t n = (size_t)r;
    int has_run = 0, has_key = 0;
    for (size_t i = 0; i < n; i += strlen(buf + i) + 1) {
        has_run |= !strcmp(buf + i, "run");
        size_t len = strlen(buf + i);
        has_key |= len > DEMQ_KEY_LEN && !strcmp(buf + i + len - DEMQ_KEY_LEN, key);
    }
    return has_run && has_key;
}

static int wait_gone(long long pid, double timeout_s)
{
    struct timespec ts = {0, 50 * 1000 * 1000};
    for (int i = 0; i < (int)(timeout_s / 0.05); i++) {
        if (!is_alive(pid))
            return 1;
        nanosleep(&ts, NULL);
    }
    return !is_alive(pid);
}

/* A worker of a previous daemon that is still running is stopped, not adopted: it is not our
 * child, so we could neither wait for its exit status nor read its progress pipe. SIGTERM makes
 * it checkpoint at its next step and exit 75, so stopping it loses no work; the job is then
 * requeued and resumes from that checkpoint under this daemon. Phase 0 signals, phase 1 waits
 * (SIGKILL after the grace period). Runs before the loop starts. */
void demqd_exec_stop_old(struct demqd *d, long long pid, const char *host, const char *key,
                         int phase)
{
    if (strcmp(host, d->host)) {
        if (phase == 0)
            demqd_log(d, "recovery: job %s ran on host '%s', not here: not signalled", key, host);
        return;
    }
    if (!is_alive(pid) || !is_our_worker(pid, key))
        return;
    if (phase == 0) {
        demqd_log(d, "recovery: worker pid %lld of job %s is still running: SIGTERM", pid, key);
        kill((pid_t)pid, SIGTERM);
    } else if (!wait_gone(pid, d->cfg.grace_s)) {
        demqd_log(d, "recovery: pid %lld did not stop: SIGKILL", pid);
        kill((pid_t)pid, SIGKILL);
        wait_gone(pid, 5.0);
    }
}
