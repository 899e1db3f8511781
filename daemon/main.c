/* main.c - demqd's command line, start and stop: the state directory and its lock, the log,
 * the engine, recovery of jobs a previous daemon left running, signals, the loop. It holds no
 * queue logic (db.c) and starts no workers itself (exec.c). Also the `--exec-worker` mode that
 * every worker goes through (exec.c). */
#define _XOPEN_SOURCE 700 /* realpath */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <sysexits.h>
#include <time.h>
#include <unistd.h>

#include "demqd.h"

static const char usage[] =
    "usage: demqd [--state-dir DIR] [--workers N] [--socket PATH] [--engine PATH]\n"
    "             [--max-attempts N] [--retry-backoff SEC] [--grace SEC]\n"
    "             [--progress-interval SEC] [--checkpoint-min-wall SEC] [--idle-timeout SEC]\n"
    "             [--request-timeout SEC]\n"
    "  --state-dir DIR         demq.db, demqd.sock, jobs/, demqd.log (default $DEMQ_STATE or\n"
    "                          ./demq-state)\n"
    "  --workers N             concurrent workers (default: the number of cores; 0 queues\n"
    "                          jobs and runs none)\n"
    "  --socket PATH           the API's Unix socket (default DIR/demqd.sock)\n"
    "  --engine PATH           demq-engine (default $DEMQ_ENGINE, else the one beside demqd\n"
    "                          or in ../engine/)\n"
    "  --max-attempts N        crashes before a job fails (default 5)\n"
    "  --retry-backoff SEC     delay before the first retry, doubled each time (default 10)\n"
    "  --grace SEC             SIGTERM to SIGKILL when stopping a worker (default 30)\n"
    "  --progress-interval SEC the workers' progress records (default 2)\n"
    "  --checkpoint-min-wall SEC  the workers' least work between two cycle checkpoints\n"
    "                          (demq-engine run's option; default the engine's, 30)\n"
    "  --idle-timeout SEC      close an API connection idle this long (default 300)\n"
    "  --request-timeout SEC   a request must arrive whole within this, else 408 (default 30)\n"
    "Signals: SIGTERM or SIGINT stop it (workers checkpoint first; a second one kills them);\n"
    "SIGHUP reopens DIR/demqd.log (after logrotate or mv).\n"
    "API: HTTP/1.1 + JSON on the socket, schema/api.md; e.g.\n"
    "  curl --unix-socket DIR/demqd.sock http://x/v1/status\n";

static int fail(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("demqd: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return -1;
}

static int parse_num(const char *opt, const char *s, double lo, double hi, double *x)
{
    char *end;
    *x = strtod(s, &end);
    if (!*s || *end || !(*x >= lo && *x <= hi))
        return fail("%s must be a number in [%g, %g], got '%s'", opt, lo, hi, s);
    return 0;
}

static int parse_args(int argc, char **argv, struct demqd_config *c)
{
    static const struct option longopts[] = {{"state-dir", required_argument, 0, 'd'},
                                             {"workers", required_argument, 0, 'w'},
                                             {"socket", required_argument, 0, 's'},
                                             {"engine", required_argument, 0, 'e'},
                                             {"max-attempts", required_argument, 0, 'm'},
                                             {"retry-backoff", required_argument, 0, 'b'},
                                             {"grace", required_argument, 0, 'g'},
                                             {"progress-interval", required_argument, 0, 'p'},
                                             {"checkpoint-min-wall", required_argument, 0, 'C'},
                                             {"idle-timeout", required_argument, 0, 'I'},
                                             {"request-timeout", required_argument, 0, 'R'},
                                             {"help", no_argument, 0, 'h'},
                                             {"version", no_argument, 0, 'V'},
                                             {0, 0, 0, 0}};
    double x;
    int ch, rc = 0;
    while (!rc && (ch = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (ch) {
        case 'd':
            c->state_dir = optarg;
            break;
        case 's':
            c->socket_path = optarg;
            break;
        case 'e':
            c->engine = optarg;
            break;
        case 'w':
            rc = parse_num("--workers", optarg, 0, 1024, &x);
            c->workers = (int)x;
            break;
        case 'm':
            rc = parse_num("--max-attempts", optarg, 1, 1000, &x);
            c->max_attempts = (int)x;
            break;
        case 'b':
            rc = parse_num("--retry-backoff", optarg, 0, 86400, &c->backoff_s);
            break;
        case 'g':
            rc = parse_num("--grace", optarg, 0, 3600, &c->grace_s);
            break;
        case 'p':
            rc = parse_num("--progress-interval", optarg, 0.01, 3600, &c->progress_interval_s);
            break;
        case 'C':
            rc = parse_num("--checkpoint-min-wall", optarg, 0, 86400, &c->checkpoint_min_wall_s);
            break;
        case 'I':
            rc = parse_num("--idle-timeout", optarg, 0.1, 86400, &c->idle_timeout_s);
            break;
        case 'R':
            rc = parse_num("--request-timeout", optarg, 0.1, 3600, &c->request_timeout_s);
            break;
        case 'h':
            fputs(usage, stdout);
            exit(0);
        case 'V':
            printf("demqd %s\n", DEMQD_VERSION);
            exit(0);
        default:
            fputs(usage, stderr);
            return -1;
        }
    }
    if (!rc && optind < argc)
        rc = fail("unexpected argument '%s' (see --help)", argv[optind]);
    return rc;
}

static char *join(const char *a, const char *b)
{
    size_t n = strlen(a) + strlen(b) + 2;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s/%s", a, b);
    return s;
}

static int find_engine(struct demqd_config *c)
{
    char self[4096];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0)
        return fail("cannot read /proc/self/exe: %s", strerror(errno));
    self[n] = 0;
    c->self_exe = strdup(self);
    if (!c->engine)
        c->engine = getenv("DEMQ_ENGINE");
    if (c->engine) {
        char *abs = realpath(c->engine, NULL);
        if (!abs || access(abs, X_OK))
            return fail("engine '%s' is not an executable file", c->engine);
        c->engine = abs;
        return 0;
    }
    *strrchr(self, '/') = 0;
    static const char *const tries[] = {"demq-engine", "../engine/demq-engine"};
    for (int i = 0; i < 2; i++) {
        char *p = join(self, tries[i]), *abs = p ? realpath(p, NULL) : NULL;
        free(p);
        if (abs && !access(abs, X_OK)) {
            c->engine = abs;
            return 0;
        }
        free(abs);
    }
    return fail("no demq-engine beside '%s' nor in ../engine/: use --engine or $DEMQ_ENGINE", self);
}

/* "demq-engine 0.1.0 (...)" from `ENGINE --version`, before the loop starts. */
static int engine_version(const char *engine, char *out, size_t n_out)
{
    int fds[2];
    if (pipe(fds))
        return fail("pipe: %s", strerror(errno));
    pid_t pid = fork();
    if (pid == 0) {
        dup2(fds[1], 1);
        close(fds[0]);
        execl(engine, engine, "--version", (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    char buf[256] = "";
    ssize_t n = pid > 0 ? read(fds[0], buf, sizeof buf - 1) : -1;
    close(fds[0]);
    int status = 0;
    if (pid > 0)
        waitpid(pid, &status, 0);
    buf[n > 0 ? n : 0] = 0;
    char name[64], version[64];
    if (pid < 0 || !WIFEXITED(status) || WEXITSTATUS(status) ||
        sscanf(buf, "%63s %63s", name, version) != 2 || strcmp(name, "demq-engine"))
        return fail("'%s --version' did not say 'demq-engine VERSION'", engine);
    snprintf(out, n_out, "%s", version);
    return 0;
}

/* Trust, as sshd's StrictModes: the state directory holds the queue, the socket a client
 * believes and the job directories a worker writes into, so nobody but this user (and root)
 * may be able to change it or any directory above it. A directory writable by group or others
 * is refused, unless it is sticky (as /tmp: others cannot rename or remove what is ours), and
 * the state directory itself must be ours and writable by us alone. */
static int check_owner_mode(const char *path, const struct stat *st, int is_self)
{
    const uid_t me = geteuid();
    if (is_self && st->st_uid != me)
        return fail("'%s' is owned by uid %u, not by this user (%u): refusing to trust it", path,
                    (unsigned)st->st_uid, (unsigned)me);
    if (!is_self && st->st_uid != me && st->st_uid != 0)
        return fail("'%s' is owned by uid %u (not by this user nor root): refusing to trust it",
                    path, (unsigned)st->st_uid);
    if ((st->st_mode & (S_IWGRP | S_IWOTH)) && (is_self || !(st->st_mode & S_ISVTX)))
        return fail("'%s' is writable by group or others (mode %04o): refusing to trust it "
                    "(chmod go-w '%s')",
                    path, (unsigned)(st->st_mode & 07777), path);
    return 0;
}

/* path (absolute, resolved) and every directory above it */
static int check_trusted_dir(const char *path, int is_self)
{
    char buf[PATH_MAX];
    if (snprintf(buf, sizeof buf, "%s", path) >= (int)sizeof buf)
        return fail("'%s': path too long", path);
    for (int self = is_self;; self = 0) {
        struct stat st;
        if (lstat(buf[0] ? buf : "/", &st))
            return fail("cannot stat '%s': %s", buf[0] ? buf : "/", strerror(errno));
        if (!S_ISDIR(st.st_mode))
            return fail("'%s' is not a directory", buf);
        if (check_owner_mode(buf[0] ? buf : "/", &st, self))
            return -1;
        char *slash = strrchr(buf, '/');
        if (!slash || !buf[0])
            return 0;
        *slash = 0;
    }
}

/* The directory the socket goes into (the state dir, or --socket's): trusted like the state
 * dir's parents (a sticky /tmp is fine: nobody else can replace our socket there). */
static int check_socket_dir(const char *socket_path)
{
    char dir[PATH_MAX];
    if (snprintf(dir, sizeof dir, "%s", socket_path) >= (int)sizeof dir)
        return fail("socket path '%s' is too long", socket_path);
    char *slash = strrchr(dir, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else
        slash[slash == dir] = 0; /* "/x.sock": "/" */
    char *abs = realpath(dir, NULL);
    if (!abs)
        return fail("socket directory '%s': %s", dir, strerror(errno));
    int rc = check_trusted_dir(abs, 0);
    free(abs);
    return rc;
}

/* demq.db (and its -wal, -shm): if there, regular files of ours, not symlinks */
static int check_db_file(const char *state_dir)
{
    static const char *const names[] = {"demq.db", "demq.db-wal", "demq.db-shm"};
    for (int i = 0; i < 3; i++) {
        char *p = join(state_dir, names[i]);
        struct stat st;
        int rc = 0;
        if (!p)
            rc = fail("out of memory");
        else if (lstat(p, &st) == 0 && !S_ISREG(st.st_mode))
            rc = fail("'%s' is not a regular file: refusing to trust it", p);
        else if (lstat(p, &st) == 0)
            rc = check_owner_mode(p, &st, 1);
        free(p);
        if (rc)
            return rc;
    }
    return 0;
}

/* jobs/: a directory of ours, not a symlink, writable by us alone */
static int check_jobs_dir(const char *jobs)
{
    int fd = open(jobs, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0)
        return fail("'%s' is not a directory (or a symlink): %s", jobs, strerror(errno));
    struct stat st;
    int rc = fstat(fd, &st) ? fail("cannot stat '%s': %s", jobs, strerror(errno))
                            : check_owner_mode(jobs, &st, 1);
    close(fd);
    return rc;
}

/* The state directory, made absolute, and its lock: flock on demqd.lock, held for the
 * daemon's life (released by the kernel when it dies, so a crash never leaves it stale). */
static int open_state(struct demqd *d)
{
    struct demqd_config *c = &d->cfg;
    if (mkdir(c->state_dir, 0700) && errno != EEXIST)
        return fail("cannot create state dir '%s': %s", c->state_dir, strerror(errno));
    char *abs = realpath(c->state_dir, NULL);
    if (!abs)
        return fail("state dir '%s': %s", c->state_dir, strerror(errno));
    c->state_dir = abs;
    if (check_trusted_dir(abs, 1))
        return -1;
    char *lock = join(abs, "demqd.lock"), *jobs = join(abs, "jobs"), *log = join(abs, "demqd.log");
    int fd = open(lock, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600), rc = 0, err;
    if (fd < 0)
        rc = fail("cannot open '%s': %s", lock, strerror(errno));
    else if (flock(fd, LOCK_EX | LOCK_NB)) {
        char pid[32] = "";
        ssize_t n = read(fd, pid, sizeof pid - 1);
        pid[n > 0 ? n : 0] = 0;
        pid[strcspn(pid, "\n")] = 0;
        rc = fail("state dir '%s' is in use by another demqd (pid %s)", abs, pid[0] ? pid : "?");
    } else {
        char pid[32];
        int n = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
        if (ftruncate(fd, 0) || pwrite(fd, pid, (size_t)n, 0) != n)
            rc = fail("cannot write '%s': %s", lock, strerror(errno));
    }
    if (!rc && mkdir(jobs, 0755) && errno != EEXIST)
        rc = fail("cannot create '%s': %s", jobs, strerror(errno));
    if (!rc)
        rc = check_jobs_dir(jobs);
    if (!rc && (err = demqd_log_open(d, log)) < 0)
        rc = fail("cannot open '%s': %s", log, strerror(-err));
    if (!c->socket_path)
        c->socket_path = join(abs, "demqd.sock");
    if (!rc)
        rc = check_socket_dir(c->socket_path);
    if (!rc)
        rc = check_db_file(abs);
    free(lock);
    free(jobs);
    free(log);
    return rc; /* the lock fd stays open (O_CLOEXEC: workers do not inherit it) */
}

static void close_any(uv_handle_t *h, void *arg)
{
    (void)arg;
    if (!uv_is_closing(h))
        uv_close(h, NULL);
}

static void on_drained(struct demqd *d)
{
    demqd_log(d, "all workers stopped: exiting");
    uv_walk(d->loop, close_any, NULL);
}

/* SIGTERM/SIGINT: no new requests or workers; every worker is asked to checkpoint (SIGTERM,
 * exit 75: its job returns to queued); the loop ends when the last one is gone. A second signal
 * kills the workers at once (their jobs resume from their last checkpoints). */
static void on_signal(uv_signal_t *s, int signum)
{
    struct demqd *d = s->data;
    if (d->is_stopping) { /* a second signal: no more waiting for checkpoints */
        demqd_log(d, "signal %d again: SIGKILL to %d worker(s)", signum, d->n_workers);
        demqd_exec_kill_all(d);
        return;
    }
    demqd_log(d, "signal %d: stopping %d worker(s)", signum, d->n_workers);
    d->is_stopping = 1;
    demqd_http_stop(d);
    uv_timer_stop(&d->sched_timer);
    if (d->n_workers == 0)
        on_drained(d);
    else
        demqd_exec_stop_all(d);
}

/* SIGHUP: the log file is opened again by name, so that a rotated (moved) log is continued in a
 * new file; if that fails the old descriptor is kept. */
static void on_hup(uv_signal_t *s, int signum)
{
    (void)signum;
    struct demqd *d = s->data;
    int rc = demqd_log_reopen(d);
    if (rc < 0) {
        demqd_log(d, "SIGHUP: cannot reopen '%s': %s (still writing the old one)", d->log.path,
                  strerror(-rc));
        return;
    }
    demqd_log(d, "SIGHUP: log reopened");
}

/* Room for MAX_CONNS API connections besides the workers' pipes and logs: the soft limit of
 * open files (often 1024) is raised to the hard one. */
static void raise_fd_limit(struct demqd *d)
{
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < rl.rlim_max) {
        rl.rlim_cur = rl.rlim_max > 65536 ? 65536 : rl.rlim_max;
        if (setrlimit(RLIMIT_NOFILE, &rl))
            demqd_log(d, "cannot raise the limit of open files: %s", strerror(errno));
    }
}

static int start(struct demqd *d)
{
    int rc = demqd_db_open(d, "demq.db");
    if (rc)
        return fail("%s", d->errmsg);
    rc = demqd_db_recover(d, demqd_exec_stop_old);
    if (rc < 0)
        return fail("recovery: %s", d->errmsg);
    d->n_recovered = rc; /* /v1/status tells it: 'demq daemon start' prints it */
    if (rc > 0)
        demqd_log(d, "recovery: %d job(s) were running under a previous daemon: requeued", rc);
    if (demqd_http_start(d))
        return fail("%s", d->errmsg);
    uv_timer_init(d->loop, &d->sched_timer);
    d->sched_timer.data = d;
    uv_signal_init(d->loop, &d->sigterm);
    uv_signal_init(d->loop, &d->sigint);
    d->sigterm.data = d->sigint.data = d;
    uv_signal_start(&d->sigterm, on_signal, SIGTERM);
    uv_signal_start(&d->sigint, on_signal, SIGINT);
    uv_signal_init(d->loop, &d->sighup);
    d->sighup.data = d;
    uv_signal_start(&d->sighup, on_hup, SIGHUP);
    demqd_log(d, "listening on '%s', %d worker(s), engine '%s' %s", d->cfg.socket_path,
              d->cfg.workers, d->cfg.engine, d->engine_version);
    demqd_exec_schedule(d);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && !strcmp(argv[1], "--exec-worker"))
        return demqd_exec_worker_main(argc, argv);
    static struct demqd d;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    d.log.fd = -1;
    d.on_drained = on_drained;
    d.cfg = (struct demqd_config){.workers = cores > 0 ? (int)cores : 1,
                                  .max_attempts = 5,
                                  .backoff_s = 10,
                                  .grace_s = 30,
                                  .body_limit_bytes = 1 << 20,
                                  .progress_interval_s = 2,
                                  .checkpoint_min_wall_s = -1,
                                  .idle_timeout_s = 300,
                                  .request_timeout_s = 30};
    d.cfg.state_dir = getenv("DEMQ_STATE") ? getenv("DEMQ_STATE") : "demq-state";
    if (parse_args(argc, argv, &d.cfg))
        return EX_USAGE;
    if (find_engine(&d.cfg) ||
        engine_version(d.cfg.engine, d.engine_version, sizeof d.engine_version))
        return EX_CONFIG;
    if (open_state(&d))
        return EX_UNAVAILABLE;
    if (chdir(d.cfg.state_dir))
        return fail("cannot enter '%s': %s", d.cfg.state_dir, strerror(errno)), EX_OSERR;
    if (gethostname(d.host, sizeof d.host - 1))
        snprintf(d.host, sizeof d.host, "localhost");
    signal(SIGPIPE, SIG_IGN);
    raise_fd_limit(&d);
    d.loop = uv_default_loop();
    d.started_at = demqd_now();
    if (start(&d)) {
        demqd_db_close(&d);
        return EX_SOFTWARE;
    }
    uv_run(d.loop, UV_RUN_DEFAULT);
    uv_loop_close(d.loop);
    demqd_db_close(&d);
    demqd_log(&d, "stopped");
    return 0;
}
