/* slurm.c - the Slurm executor (struct demqd_executor; the design is schema/slurm.md): one
 * `sbatch` per attempt, named demq-KEY-N, running the batch wrapper demq-slurm-job around
 * `demq-engine run`; one batched `squeue` per poll interval for every demq attempt in Slurm
 * (never one per job, never sacct); the wrapper's run record and squeue's state turned into the
 * attempt's outcome (slurm.md's table), which db.c applies. It asks db.c what to run, as
 * exec.c does, and knows nothing of local workers.
 *
 * Handle lifetimes. struct demqd_slurm (d->slurm, made by adopt and kept for the daemon's life)
 * owns two timers: the poll (repeating every --slurm-poll) and the submit timer (the next sbatch
 * after a backoff, or when a job's backoff ends). sbatch, squeue and scancel run as children
 * (child.c: each owns its process and pipe handles and frees itself after its one callback);
 * S->children lists the running ones, so that draining waits for them and a second signal
 * kills them. At most one sbatch, one squeue and one scancel run at a time. A callback never holds
 * a pointer to an attempt across the loop: sbatch's and scancel's carry the attempt's database id
 * and look it up again (an attempt may have ended meanwhile). Attempts (struct sl_attempt) live in
 * S->a from their claim (or their adoption after a restart) until their end is committed; a poll in
 * flight only marks the attempts it asked about (poll_gen), so attempts come and go freely while it
 * runs.
 *
 * The daemon stopping leaves the Slurm jobs running: they outlive demqd, and the next one
 * adopts them from the database (their names, ids, stop requests) and reconciles them with
 * its first poll. Nothing is ever resubmitted while squeue lists its name unended, nor because
 * the controller does not answer (unknown). */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "child.h"
#include "demqd.h"
#include "fault.h"

#define SBATCH_TIMEOUT_S 120.0
#define SQUEUE_TIMEOUT_S 120.0
#define SCANCEL_TIMEOUT_S 60.0
#define NAMES_PER_CALL 4000   /* one argv string holds 5461 (MAX_ARG_STRLEN, slurm.md) */
#define BACKOFF_MAX_S 600.0   /* of the sbatch backoff, doubling from --retry-backoff */
#define IDLE_NAME "demq-none" /* asked for when no attempt is in Slurm: does it answer? */
#define POLL_FIELDS "JobID:|,Name:|,State:|,exit_code:|,Reason:|,RestartCnt:|,NodeList:|"

struct sl_attempt {
    long long job_id, attempt_id, slurm_id; /* slurm_id 0: not known (yet) */
    int n;
    char key[DEMQ_KEY_LEN + 1], name[64];
    int is_submitting; /* its sbatch runs */
    int is_stopping;   /* cancel or hold: scancel it */
    int is_stop_sent;  /* ... sent (cleared if scancel failed: sent again) */
    int is_dirty;      /* what the polls saw differs from the database's row */
    unsigned poll_gen; /* the poll that asked about it */
    char state[32], reason[64], node[128];
    int restarts, is_listed, raw_exit;
    double gone_since;                /* first seen ended or not listed without a record (0: not) */
    uint64_t progress_hash;           /* of the last progress record stored (0: none) */
    char submit_error[512];           /* sbatch failed but may have submitted it: its message */
    int is_ending;                    /* the poll being recorded ends it */
    struct demqd_resume resumed_from; /* the checkpoints on disk when sbatch ran */
};

struct demqd_slurm {
    struct demqd *d;
    uv_timer_t poll_timer, submit_timer;
    struct sl_attempt **a; /* the attempts in Slurm (claimed, submitted, adopted) */
    int n_a, cap_a;
    struct demqd_child *children, *squeue, *sbatch, *scancel;
    /* the poll in flight: its calls (NAMES_PER_CALL names each), their output so far */
    unsigned poll_gen;
    char **calls;
    int n_calls, next_call, is_poll_failed;
    char *poll_out;
    size_t n_poll_out;
    double poll_started;
    /* the controller as the polls saw it */
    int reachable; /* -1 no poll yet, 0 no, 1 yes */
    double polled_at, unreachable_since, last_poll_ms;
    char unreachable_msg[512];
    unsigned long long n_polls, n_squeue_calls, n_sbatch_calls;
    /* sbatch */
    double backoff_s, backoff_until, sbatch_error_at;
    char sbatch_error[512];
    int is_draining, is_drained;
};

static void slurm_schedule(struct demqd *d);
static void send_scancel(struct demqd_slurm *S, struct sl_attempt *a);

/* ---- the attempts in Slurm ---------------------------------------------------------------- */

static struct sl_attempt *attempt_add(struct demqd_slurm *S, long long job_id, long long attempt_id,
                                      int n, const char *key, const char *name)
{
    if (S->n_a == S->cap_a) {
        int cap = S->cap_a ? 2 * S->cap_a : 64;
        /* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers */
        struct sl_attempt **b = realloc(S->a, (size_t)cap * sizeof *b);
        if (!b)
            return NULL;
        S->a = b;
        S->cap_a = cap;
    }
    struct sl_attempt *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    a->job_id = job_id;
    a->attempt_id = attempt_id;
    a->n = n;
    a->restarts = -1;
    snprintf(a->key, sizeof a->key, "%s", key);
    snprintf(a->name, sizeof a->name, "%s", name);
    S->a[S->n_a++] = a;
    return a;
}

static void attempt_remove(struct demqd_slurm *S, struct sl_attempt *a)
{
    for (int i = 0; i < S->n_a; i++)
        if (S->a[i] == a) {
            S->a[i] = S->a[--S->n_a];
            free(a);
            return;
        }
}

static struct sl_attempt *by_attempt_id(struct demqd_slurm *S, long long attempt_id)
{
    for (int i = 0; i < S->n_a; i++)
        if (S->a[i]->attempt_id == attempt_id)
            return S->a[i];
    return NULL;
}

static int by_name_cmp(const void *x, const void *y)
{
    return strcmp((*(struct sl_attempt *const *)x)->name, (*(struct sl_attempt *const *)y)->name);
}

/* ---- children: what each call carries back --------------------------------------------- */

struct sl_call { /* what sbatch's call carries back */
    struct demqd_slurm *S;
    long long attempt_id;
};

static void maybe_drained(struct demqd_slurm *S)
{
    if (S->is_draining && !S->children && !S->is_drained) {
        S->is_drained = 1;
        S->d->on_drained(S->d);
    }
}

/* the first lines of a command's stderr as one line: "sbatch: error: ...; sbatch: ..." */
static void one_line(const char *text, char *out, size_t n_out)
{
    size_t o = 0;
    for (const char *p = text; *p && o + 3 < n_out; p++) {
        if (*p == '\n') {
            if (p[1] && o)
                o += (size_t)snprintf(out + o, n_out - o, "; ");
        } else if ((unsigned char)*p >= ' ') {
            out[o++] = *p;
        }
    }
    out[o < n_out ? o : n_out - 1] = 0;
}

static void why_failed(const struct demqd_child *c, const char *what, char *out, size_t n_out)
{
    char err[300];
    one_line(c->err, err, sizeof err);
    if (c->is_timed_out)
        snprintf(out, n_out, "%s did not answer within its timeout: killed%s%s", what,
                 err[0] ? ": " : "", err);
    else if (c->term_signal)
        snprintf(out, n_out, "%s killed by signal %d%s%s", what, c->term_signal, err[0] ? ": " : "",
                 err);
    else
        snprintf(out, n_out, "%s exited %d%s%s", what, c->status, err[0] ? ": " : "",
                 err[0] ? err : "");
}

static int start_child(struct demqd_slurm *S, struct demqd_args *args, double timeout_s,
                       demqd_child_done done, void *data, struct demqd_child **out)
{
    struct demqd *d = S->d;
    if (args->is_full) {
        snprintf(d->errmsg, sizeof d->errmsg, "the command line of '%s' is too long",
                 args->argv[0]);
        return -E2BIG;
    }
    return demqd_child_start(d->loop, args->argv, timeout_s, done, data, &S->children, out,
                             d->errmsg, sizeof d->errmsg);
}

/* ---- scancel: cancel and hold ----------------------------------------------------------- */

#define SCANCEL_IDS_MAX 150 /* Slurm job ids per scancel call */

/* what a scancel call carries back: the attempts it was for */
struct sl_cancel {
    struct demqd_slurm *S;
    int n;
    long long attempt_id[SCANCEL_IDS_MAX];
};

static void run_scancel(struct demqd_slurm *S);

static void scancel_done(struct demqd_child *c)
{
    struct sl_cancel *k = c->data;
    struct demqd_slurm *S = k->S;
    S->scancel = NULL;
    if (c->status != 0) { /* e.g. one of them ended meanwhile: the others are sent again */
        char why[512];
        why_failed(c, "scancel", why, sizeof why);
        demqd_log(S->d, "%s: sent again at the next poll to those still in Slurm", why);
        for (int i = 0; i < k->n; i++) {
            struct sl_attempt *a = by_attempt_id(S, k->attempt_id[i]);
            if (a)
                a->is_stop_sent = 0;
        }
    }
    free(k);
    run_scancel(S);
    maybe_drained(S);
}

static int wants_scancel(const struct demqd_slurm *S, const struct sl_attempt *a)
{
    return a->is_stopping && !a->is_stop_sent && !a->is_submitting && !S->is_draining;
}

/* The ids of the attempts to stop (up to SCANCEL_IDS_MAX), or else one by name (its id not
 * known: adopted from a daemon that died before sbatch answered); 0 if there is none. */
static int scancel_args(struct demqd_slurm *S, struct demqd_args *args, struct sl_cancel *k)
{
    demqd_args_init(args);
    demqd_arg(args, "scancel");
    for (int i = 0; i < S->n_a && k->n < SCANCEL_IDS_MAX; i++)
        if (wants_scancel(S, S->a[i]) && S->a[i]->slurm_id > 0) {
            demqd_argf(args, "%lld", S->a[i]->slurm_id);
            k->attempt_id[k->n++] = S->a[i]->attempt_id;
        }
    for (int i = 0; i < S->n_a && k->n == 0; i++)
        if (wants_scancel(S, S->a[i])) {
            demqd_argf(args, "--name=%s", S->a[i]->name);
            k->attempt_id[k->n++] = S->a[i]->attempt_id;
        }
    return k->n;
}

/* One scancel at a time for every stop asked for meanwhile (a cancel of a whole sweep is a
 * few calls, not one process per job); the engines get SIGTERM, checkpoint and exit 75. */
static void run_scancel(struct demqd_slurm *S)
{
    if (S->scancel || S->is_draining)
        return;
    struct demqd_args args;
    struct sl_cancel *k = calloc(1, sizeof *k);
    if (!k)
        return;
    k->S = S;
    if (!scancel_args(S, &args, k) ||
        start_child(S, &args, SCANCEL_TIMEOUT_S, scancel_done, k, &S->scancel)) {
        if (k->n)
            demqd_log(S->d, "%s", S->d->errmsg);
        free(k);
        return;
    }
    for (int i = 0; i < k->n; i++)
        by_attempt_id(S, k->attempt_id[i])->is_stop_sent = 1;
    demqd_log(S->d, "scancel of %d attempt(s): %s%s", k->n, args.argv[1], k->n > 1 ? " ..." : "");
}

static void send_scancel(struct demqd_slurm *S, struct sl_attempt *a)
{
    if (wants_scancel(S, a))
        run_scancel(S);
}

static void slurm_stop_job(struct demqd *d, const char *key)
{
    struct demqd_slurm *S = d->slurm;
    for (int i = 0; i < S->n_a; i++)
        if (!strcmp(S->a[i]->key, key)) {
            S->a[i]->is_stopping = 1;
            send_scancel(S, S->a[i]); /* or once sbatch has answered */
        }
}

/* ---- sbatch: submission ------------------------------------------------------------------ */

/* --signal=B:USR1@LEAD: 180 s before the limit (Slurm's timer is coarse: up to a minute
 * early), half the limit for limits under 6 minutes (a 1-minute test limit) */
static int signal_lead_s(const struct demqd_config *cfg)
{
    if (cfg->slurm_time_s > 0 && cfg->slurm_time_s < 360)
        return cfg->slurm_time_s >= 2 ? (int)(cfg->slurm_time_s / 2) : 1;
    return 180;
}

static void sbatch_args(struct demqd *d, struct demqd_args *a, const struct demqd_claim *c,
                        const char *dir)
{
    const struct demqd_config *cfg = &d->cfg;
    demqd_args_init(a);
    demqd_arg(a, "sbatch");
    demqd_arg(a, "--parsable");
    demqd_argf(a, "--job-name=%s", c->job_name);
    demqd_argf(a, "--chdir=%s", dir);
    demqd_argf(a, "--output=%s/%s/%d.log", dir, DEMQ_JOB_ATTEMPTS, c->attempt_n);
    demqd_arg(a, "--open-mode=append");
    demqd_arg(a, "--requeue");
    demqd_argf(a, "--signal=B:USR1@%d", signal_lead_s(cfg));
    if (cfg->slurm_time)
        demqd_argf(a, "--time=%s", cfg->slurm_time);
    if (cfg->slurm_partition)
        demqd_argf(a, "--partition=%s", cfg->slurm_partition);
    if (cfg->slurm_account)
        demqd_argf(a, "--account=%s", cfg->slurm_account);
    if (cfg->slurm_qos)
        demqd_argf(a, "--qos=%s", cfg->slurm_qos);
    for (int i = 0; i < cfg->n_slurm_sbatch_args; i++)
        demqd_arg(a, cfg->slurm_sbatch_args[i]);
    demqd_arg(a, cfg->slurm_wrapper);
    demqd_arg(a, "--attempt");
    demqd_argf(a, "%d", c->attempt_n);
    demqd_arg(a, cfg->engine);
    demqd_argf(a, "%s", dir);
    demqd_args_job(d, a, c);
}

/* sbatch failed: nothing is submitted until the backoff (doubling from --retry-backoff, at
 * most BACKOFF_MAX_S) has passed, whatever the job: a bad partition or account fails every
 * job alike, so trying the next one at once would be a busy loop of sbatch calls */
static void back_off(struct demqd_slurm *S, const char *why)
{
    struct demqd *d = S->d;
    double first = d->cfg.backoff_s >= 1 ? d->cfg.backoff_s : 1;
    S->backoff_s = S->backoff_s > 0 ? fmin(2 * S->backoff_s, BACKOFF_MAX_S) : first;
    S->backoff_until = demqd_now() + S->backoff_s;
    S->sbatch_error_at = demqd_now();
    snprintf(S->sbatch_error, sizeof S->sbatch_error, "%s", why);
    demqd_log(d, "%s: no sbatch for %g s", why, S->backoff_s);
}

/* The controller refused the job (it answered): the attempt did not happen. Anything else
 * (no answer, a timeout, a kill) may have submitted it anyway: the poll decides (a name that
 * never shows up is lost, schema/slurm.md). */
static int is_refusal(const struct demqd_child *c)
{
    return c->status > 0 && !c->is_timed_out &&
           (strstr(c->err, "Batch job submission failed") || strstr(c->err, "error: invalid") ||
            strstr(c->err, "error: Invalid") || strstr(c->err, "unrecognized option") ||
            strstr(c->err, "error: Unable to open file"));
}

static void submit_failed(struct demqd_slurm *S, struct sl_attempt *a, struct demqd_child *c)
{
    struct demqd *d = S->d;
    char why[512], error[600];
    why_failed(c, "sbatch", why, sizeof why);
    back_off(S, why);
    a->is_submitting = 0;
    if (!is_refusal(c)) { /* maybe submitted: keep it, the poll will tell */
        snprintf(a->submit_error, sizeof a->submit_error, "%s", why);
        return;
    }
    snprintf(error, sizeof error, "%s (retried in %g s)", why, S->backoff_s);
    const struct demqd_end e = {
        .exit_status = -1, .hint = "submit-error", .error = error, .retry_at = S->backoff_until};
    if (demqd_db_end(d, a->job_id, a->attempt_id, &e))
        demqd_log(d, "cannot record the end of job %s attempt %d: %s", a->key, a->n, d->errmsg);
    attempt_remove(S, a);
}

static void submitted(struct demqd_slurm *S, struct sl_attempt *a, long long id)
{
    struct demqd *d = S->d;
    a->is_submitting = 0;
    a->slurm_id = id;
    snprintf(a->state, sizeof a->state, "SUBMITTED");
    S->backoff_s = 0;
    if (demqd_db_slurm_submitted(d, a->attempt_id, id, a->resumed_from))
        demqd_log(d, "job %s: cannot record Slurm job %lld: %s", a->key, id, d->errmsg);
    demqd_log(d, "job %s attempt %d submitted: Slurm job %lld (%s)", a->key, a->n, id, a->name);
    send_scancel(S, a); /* cancelled while sbatch ran */
}

static void sbatch_done(struct demqd_child *c)
{
    struct sl_call *k = c->data;
    struct demqd_slurm *S = k->S;
    struct sl_attempt *a = by_attempt_id(S, k->attempt_id);
    S->sbatch = NULL;
    free(k);
    char *end;
    long long id = strtoll(c->out, &end, 10); /* "123" or "123;cluster" */
    if (a && c->status == 0 && id > 0 && (*end == ';' || *end == '\n' || !*end))
        submitted(S, a, id);
    else if (a)
        submit_failed(S, a, c);
    maybe_drained(S);
    slurm_schedule(S->d);
}

/* The job directory (and attempts/, for sbatch's --output) exists before sbatch runs, made
 * as the local executor makes it: not through a symlink. */
static int submit(struct demqd_slurm *S, struct sl_attempt *a, const struct demqd_claim *c)
{
    struct demqd *d = S->d;
    char dir[PATH_MAX];
    int rc = demqd_jobdir_make(d, c->key, 0, dir, sizeof dir);
    if (rc < 0)
        return rc;
    a->resumed_from = demqd_jobdir_resume_point(dir);
    struct demqd_args args;
    sbatch_args(d, &args, c, dir);
    struct sl_call *k = malloc(sizeof *k);
    if (!k)
        return -ENOMEM;
    *k = (struct sl_call){S, a->attempt_id};
    /* the fault point makes starting sbatch fail, as a missing sbatch would */
    if (DEMQ_FAULT_POINT("slurm.sbatch"))
        args.argv[0] = "/nonexistent/demqd-fault-point";
    rc = start_child(S, &args, SBATCH_TIMEOUT_S, sbatch_done, k, &S->sbatch);
    if (rc) {
        free(k);
        return 1; /* sbatch itself cannot run */
    }
    a->is_submitting = 1;
    S->n_sbatch_calls++;
    return 0;
}

/* An attempt that could not be submitted at all. A job directory that cannot be made is this
 * job's problem: a crash of the attempt, as the local executor's spawn-error. sbatch that
 * cannot run is everybody's: no failure counted, and the executor backs off. */
static void not_submitted(struct demqd_slurm *S, struct sl_attempt *a, int rc)
{
    struct demqd *d = S->d;
    char error[600];
    demqd_log(d, "job %s attempt %d: %s", a->key, a->n, d->errmsg);
    int err;
    if (rc > 0) {
        back_off(S, d->errmsg);
        snprintf(error, sizeof error, "%s (retried in %g s)", d->errmsg, S->backoff_s);
        const struct demqd_end e = {.exit_status = -1,
                                    .hint = "submit-error",
                                    .error = error,
                                    .retry_at = S->backoff_until};
        err = demqd_db_end(d, a->job_id, a->attempt_id, &e);
    } else {
        err = demqd_db_finish(d, a->job_id, a->attempt_id, -1, 0, "spawn-error", NULL);
    }
    if (err)
        demqd_log(d, "cannot record the end of job %s attempt %d: %s", a->key, a->n, d->errmsg);
    attempt_remove(S, a);
}

static void on_submit_timer(uv_timer_t *t)
{
    struct demqd_slurm *S = t->data;
    slurm_schedule(S->d);
}

static void wake_at(struct demqd_slurm *S, double when)
{
    double ms = (when - demqd_now()) * 1000.0 + 1.0;
    uv_timer_start(&S->submit_timer, on_submit_timer, ms < 1 ? 1 : (uint64_t)ms, 0);
}

/* One sbatch at a time, while fewer than --slurm-max-jobs attempts are in Slurm: the next
 * one starts when it has answered. */
static void slurm_schedule(struct demqd *d)
{
    struct demqd_slurm *S = d->slurm;
    if (d->is_stopping || S->sbatch)
        return;
    if (demqd_now() < S->backoff_until) {
        wake_at(S, S->backoff_until);
        return;
    }
    while (!S->sbatch && S->n_a < d->cfg.slurm_max_jobs) {
        struct demqd_claim c = {.executor = "slurm", .name_prefix = "demq-"};
        int rc = demqd_db_claim(d, &c);
        if (rc == -ENOENT)
            break;
        if (rc) {
            demqd_log(d, "cannot claim a job: %s", d->errmsg);
            wake_at(S, demqd_now() + 1);
            return;
        }
        struct sl_attempt *a =
            attempt_add(S, c.job_id, c.attempt_id, c.attempt_n, c.key, c.job_name);
        rc = a ? submit(S, a, &c) : -ENOMEM;
        if (rc && a)
            not_submitted(S, a, rc);
        demqd_claim_release(&c);
        if (rc && demqd_now() < S->backoff_until)
            break;
    }
    double next = S->n_a < d->cfg.slurm_max_jobs && !S->sbatch ? demqd_db_next_eligible(d) : 0;
    if (next > 0)
        wake_at(S, next);
}

/* ---- the run record (schema/slurm.md): JOBDIR/slurm/attempt-N.json ---------------------- */

struct sl_record {
    int is_exited, has_status, status, has_code, code, sig, restarts;
    long long slurm_id;
    char name[64], host[128];
};

static int read_small(struct demqd *d, const char *key, const char *name, char *buf, size_t n)
{
    int fd = demqd_jobdir_open(d, key, name);
    if (fd < 0)
        return fd;
    ssize_t got = read(fd, buf, n - 1);
    close(fd);
    if (got < 0)
        return -EIO;
    buf[got] = 0;
    return (int)got;
}

static long long int_or(json_t *o, const char *k, long long dflt)
{
    json_t *v = json_object_get(o, k);
    return json_is_integer(v) ? json_integer_value(v) : dflt;
}

/* 0 and r, or -1 if there is no record (or none readable as one) */
static int read_record(struct demqd *d, const struct sl_attempt *a, struct sl_record *r)
{
    char name[64], buf[4096];
    snprintf(name, sizeof name, "%s/attempt-%d.json", DEMQ_JOB_SLURM, a->n);
    if (read_small(d, a->key, name, buf, sizeof buf) <= 0)
        return -1;
    json_t *o = json_loads(buf, 0, NULL);
    const char *fmt = json_string_value(json_object_get(o, "format"));
    if (!fmt || strcmp(fmt, "demq-slurm-run")) {
        json_decref(o);
        return -1;
    }
    const char *state = json_string_value(json_object_get(o, "state"));
    r->is_exited = state && !strcmp(state, "exited");
    r->has_status = json_is_integer(json_object_get(o, "status"));
    r->status = (int)int_or(o, "status", -1);
    r->has_code = json_is_integer(json_object_get(o, "exit_code"));
    r->code = (int)int_or(o, "exit_code", -1);
    r->sig = (int)int_or(o, "signal", 0);
    r->restarts = (int)int_or(o, "restart_count", -1);
    r->slurm_id = int_or(o, "slurm_job_id", 0);
    const char *s = json_string_value(json_object_get(o, "slurm_job_name"));
    snprintf(r->name, sizeof r->name, "%s", s ? s : "");
    s = json_string_value(json_object_get(o, "host"));
    snprintf(r->host, sizeof r->host, "%s", s ? s : "");
    json_decref(o);
    return 0;
}

/* Is the record about the attempt's last run (slurm.md)? exited, this attempt's name and id,
 * and while squeue lists the job, of its latest run (a lower restart_count: the last run left
 * no end). */
static int is_about_last_run(struct demqd *d, const struct sl_attempt *a, const struct sl_record *r)
{
    if (!r->is_exited || strcmp(r->name, a->name))
        return 0;
    if (a->slurm_id > 0 && r->slurm_id != a->slurm_id) {
        demqd_log(d, "job %s: the record of %s is of Slurm job %lld, not %lld: ignored", a->key,
                  a->name, r->slurm_id, a->slurm_id);
        return 0;
    }
    return !a->is_listed || a->restarts < 0 || r->restarts == a->restarts;
}

/* ---- the outcome of an attempt (slurm.md's table) ----------------------------------------- */

struct sl_end {
    struct sl_attempt *a;
    struct demqd_end e;
    struct demqd_resume now; /* the job directory's resume point when the end is recorded */
    char error[600];
};

static const char *const ended_states[] = {"COMPLETED", "FAILED",    "CANCELLED",
                                           "TIMEOUT",   "NODE_FAIL", "PREEMPTED",
                                           "BOOT_FAIL", "DEADLINE",  "OUT_OF_MEMORY"};

static int is_ended(const char *state)
{
    for (size_t i = 0; i < sizeof ended_states / sizeof ended_states[0]; i++)
        if (!strcmp(state, ended_states[i]))
            return 1;
    return 0;
}

/* the end the record says: the engine's exit code, or the signal that killed it */
static void end_from_record(const struct sl_attempt *a, const struct sl_record *r, struct sl_end *x)
{
    const char *where = r->host[0] ? r->host : "?";
    x->e = (struct demqd_end){.exit_status = -1};
    if (!r->has_status) {
        snprintf(x->error, sizeof x->error,
                 "Slurm job %lld on %s: the engine's status was lost (the wrapper's waiter died)",
                 a->slurm_id, where);
    } else if (r->sig > 0) {
        x->e.term_signal = r->sig;
        snprintf(x->error, sizeof x->error, "engine killed by signal %d (Slurm job %lld on %s)",
                 r->sig, a->slurm_id, where);
    } else {
        x->e.exit_status = r->code;
        enum demq_outcome o = demq_exit_outcome(r->code, 0);
        if (o == DEMQ_OUTCOME_CRASHED)
            snprintf(x->error, sizeof x->error,
                     "engine exited %d (%s) in Slurm job %lld on %s: see the attempt's log",
                     r->code, demq_exit_reason(r->code), a->slurm_id, where);
    }
    x->e.error = x->error[0] ? x->error : NULL;
}

/* ended (or gone) with no record about its last run, exit_grace_s later */
static void end_without_record(const struct sl_attempt *a, struct sl_end *x)
{
    x->e = (struct demqd_end){.exit_status = -1, .error = x->error};
    if (a->is_listed) {
        int rc = a->raw_exit >> 8, sig = a->raw_exit & 127;
        char how[64] = "";
        if (sig)
            snprintf(how, sizeof how, ", signal %d", sig);
        else if (rc)
            snprintf(how, sizeof how, ", exit %d", rc);
        snprintf(x->error, sizeof x->error, "Slurm job %lld: %s%s (%s)%s, no exit record",
                 a->slurm_id, a->state, how, a->reason,
                 sig == 9 && !strcmp(a->reason, "JobLaunchFailure") ? ": the batch shell was killed"
                                                                    : "");
    } else if (a->slurm_id > 0) {
        snprintf(x->error, sizeof x->error,
                 "Slurm job %lld (%s) is gone from squeue with no exit record (lost by the "
                 "controller, or purged after MinJobAge)",
                 a->slurm_id, a->name);
    } else { /* sbatch never confirmed it: as a worker lost in a daemon crash */
        x->e.hint = "lost";
        snprintf(x->error, sizeof x->error, "%.480s%s%s never appeared in squeue",
                 a->submit_error[0] ? a->submit_error : "", a->submit_error[0] ? "; " : "",
                 a->name);
    }
}

/* What to do about one attempt the poll asked about: 1 and x if it has ended, else 0. */
static int judge(struct demqd_slurm *S, struct sl_attempt *a, struct sl_end *x)
{
    struct demqd *d = S->d;
    if (a->is_listed && !is_ended(a->state)) {
        a->gone_since = 0;
        return 0;
    }
    struct sl_record r;
    x->a = a;
    x->error[0] = 0;
    if (read_record(d, a, &r) == 0 && is_about_last_run(d, a, &r)) {
        if (!a->node[0] && r.host[0]) {
            snprintf(a->node, sizeof a->node, "%s", r.host);
            a->is_dirty = 1;
        }
        end_from_record(a, &r, x);
        return 1;
    }
    if (a->is_stopping && a->is_stop_sent) {
        /* our own scancel, before the job could record an end (it was pending): no wait */
        x->e = (struct demqd_end){.exit_status = -1, .hint = "cancelled"};
        return 1;
    }
    const double now = demqd_now();
    if (a->gone_since == 0)
        a->gone_since = now;
    if (now - a->gone_since < d->cfg.slurm_exit_grace_s)
        return 0; /* the record may lag (NFS): wait */
    end_without_record(a, x);
    return 1;
}

/* ---- the poll: one squeue for every attempt in Slurm -------------------------------------- */

/* a line of the poll: JobID|Name|State|exit_code|Reason|RestartCnt|NodeList| */
struct sl_line {
    long long id;
    char *name, *state, *reason, *node;
    int raw_exit, restarts;
};

static int split_line(char *line, struct sl_line *l)
{
    char *f[8];
    int n = 0;
    for (char *p = line; n < 8; n++) {
        f[n] = p;
        char *bar = strchr(p, '|');
        if (!bar)
            break;
        *bar = 0;
        p = bar + 1;
    }
    if (n < 7)
        return -1;
    l->id = strtoll(f[0], NULL, 10);
    l->name = f[1];
    l->state = f[2];
    l->raw_exit = (int)strtol(f[3], NULL, 10);
    l->reason = f[4];
    l->restarts = (int)strtol(f[5], NULL, 10);
    l->node = strcmp(f[6], "(null)") ? f[6] : "";
    return 0;
}

static void set_text(char *dst, size_t n, const char *src, int *changed)
{
    if (strncmp(dst, src, n - 1)) {
        snprintf(dst, n, "%s", src);
        *changed = 1;
    }
}

/* what squeue said of one attempt */
static void seen(struct demqd *d, struct sl_attempt *a, const struct sl_line *l)
{
    if (a->is_listed && !is_ended(a->state) && is_ended(l->state))
        return; /* a second row of the same name: the unended one stands */
    if (a->slurm_id > 0 && l->id != a->slurm_id)
        demqd_log(d, "job %s: Slurm lists %s as job %lld, sbatch said %lld", a->key, a->name, l->id,
                  a->slurm_id);
    int changed = a->slurm_id != l->id || a->restarts != l->restarts;
    a->slurm_id = l->id;
    a->restarts = l->restarts;
    a->raw_exit = l->raw_exit;
    set_text(a->state, sizeof a->state, l->state, &changed);
    set_text(a->reason, sizeof a->reason, l->reason, &changed);
    if (l->node[0])
        set_text(a->node, sizeof a->node, l->node, &changed);
    a->is_listed = 1;
    a->is_dirty |= changed;
}

static void parse_poll(struct demqd_slurm *S)
{
    if (S->n_a == 0)
        return;
    /* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers */
    qsort(S->a, (size_t)S->n_a, sizeof *S->a, by_name_cmp);
    char *save = NULL;
    for (char *line = strtok_r(S->poll_out, "\n", &save); line;
         line = strtok_r(NULL, "\n", &save)) {
        struct sl_line l;
        if (split_line(line, &l))
            continue;
        struct sl_attempt key, *kp = &key, **hit;
        snprintf(key.name, sizeof key.name, "%s", l.name);
        /* NOLINTNEXTLINE(bugprone-sizeof-expression): an array of pointers */
        hit = bsearch(&kp, S->a, (size_t)S->n_a, sizeof *S->a, by_name_cmp);
        if (hit && (*hit)->poll_gen == S->poll_gen && !(*hit)->is_submitting)
            seen(S->d, *hit, &l);
    }
}

static uint64_t fnv1a(const char *s)
{
    uint64_t h = 14695981039346656037ull;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 1099511628211ull;
    return h ? h : 1;
}

/* The progress record of a running attempt, from JOBDIR/progress (the engine replaces it
 * atomically every --progress-interval), stored when it differs from the last one stored. */
static void read_progress(struct demqd *d, struct sl_attempt *a)
{
    char buf[4096];
    if (read_small(d, a->key, DEMQ_JOB_PROGRESS, buf, sizeof buf) <= 0)
        return;
    json_t *o = json_loads(buf, 0, NULL);
    char *s = json_is_object(o)
                  ? json_dumps(o, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17))
                  : NULL;
    uint64_t h = s ? fnv1a(s) : 0;
    if (s && h != a->progress_hash && demqd_db_progress(d, a->job_id, s) == 0)
        a->progress_hash = h;
    free(s);
    json_decref(o);
}

/* running in Slurm, or ending now: its progress file is read */
static int has_progress(const struct sl_attempt *a)
{
    return a->is_ending ||
           (a->is_listed && (!strcmp(a->state, "RUNNING") || !strcmp(a->state, "COMPLETING")));
}

/* Everything one poll learned, in one transaction: the attempts' Slurm state, progress, and
 * the ends. In memory, ended attempts go only once that is committed (else the next poll
 * finds the same again: the records and Slurm's state stay). */
static int record_poll(struct demqd_slurm *S, struct sl_end *ends, int n_ends)
{
    struct demqd *d = S->d;
    int any = n_ends > 0;
    for (int i = 0; !any && i < S->n_a; i++)
        any = S->a[i]->is_dirty || has_progress(S->a[i]);
    if (!any) /* e.g. 1000 jobs pending, unchanged: not even a transaction */
        return 0;
    int rc = demqd_db_begin(d);
    for (int i = 0; !rc && i < S->n_a; i++) {
        struct sl_attempt *a = S->a[i];
        if (a->is_dirty) {
            const struct demqd_slurm_seen s = {a->slurm_id, a->state, a->reason,
                                               a->node[0] ? a->node : NULL, a->restarts};
            rc = demqd_db_slurm_seen(d, a->attempt_id, &s);
        }
        if (!rc && has_progress(a))
            read_progress(d, a);
    }
    for (int i = 0; !rc && i < n_ends; i++) {
        ends[i].now = demqd_jobdir_resume_of(d, ends[i].a->key);
        ends[i].e.now = &ends[i].now;
        rc = demqd_db_end_in(d, ends[i].a->job_id, ends[i].a->attempt_id, &ends[i].e);
    }
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc) {
        demqd_log(d, "cannot record the Slurm poll: %s (again at the next one)", d->errmsg);
        demqd_db_rollback(d);
        return rc;
    }
    for (int i = 0; i < S->n_a; i++)
        S->a[i]->is_dirty = 0;
    return 0;
}

static void log_end(struct demqd *d, const struct sl_end *x)
{
    const struct sl_attempt *a = x->a;
    if (x->e.hint)
        demqd_log(d, "job %s attempt %d (%s) ended: %s%s%s", a->key, a->n, a->name, x->e.hint,
                  x->e.error ? ": " : "", x->e.error ? x->e.error : "");
    else if (x->e.term_signal)
        demqd_log(d, "job %s attempt %d (Slurm job %lld) ended: signal %d", a->key, a->n,
                  a->slurm_id, x->e.term_signal);
    else
        demqd_log(d, "job %s attempt %d (Slurm job %lld, %s) ended: exit %d%s%s", a->key, a->n,
                  a->slurm_id, a->state[0] ? a->state : "gone", x->e.exit_status,
                  x->e.error ? ": " : "", x->e.error ? x->e.error : "");
}

/* x appended to the ends found so far (which grow as needed: most polls find none) */
static int add_end(struct sl_end **ends, int *n, int *cap, const struct sl_end *x)
{
    if (*n == *cap) {
        int c = *cap ? 2 * *cap : 16;
        struct sl_end *b = realloc(*ends, (size_t)c * sizeof *b);
        if (!b)
            return -ENOMEM;
        *ends = b;
        *cap = c;
    }
    struct sl_end *e = &(*ends)[(*n)++];
    *e = *x;
    if (x->e.error == x->error) /* it pointed into x */
        e->e.error = e->error;
    e->a->is_ending = 1;
    return 0;
}

/* The ends found recorded, then the attempts forgotten (or, if that failed, kept for the
 * next poll) */
static void apply_ends(struct demqd_slurm *S, struct sl_end *ends, int n_ends)
{
    if (record_poll(S, ends, n_ends) == 0) {
        for (int i = 0; i < n_ends; i++) {
            log_end(S->d, &ends[i]);
            attempt_remove(S, ends[i].a);
        }
        if (n_ends)
            slurm_schedule(S->d);
    } else {
        for (int i = 0; i < n_ends; i++)
            ends[i].a->is_ending = 0;
    }
}

static void reconcile(struct demqd_slurm *S)
{
    for (int i = 0; i < S->n_a; i++)
        if (S->a[i]->poll_gen == S->poll_gen)
            S->a[i]->is_listed = 0;
    parse_poll(S);
    struct sl_end x, *ends = NULL;
    int n_ends = 0, cap = 0, rc = 0;
    for (int i = 0; !rc && i < S->n_a; i++) {
        struct sl_attempt *a = S->a[i];
        if (a->poll_gen != S->poll_gen || a->is_submitting)
            continue;
        if (judge(S, a, &x))
            rc = add_end(&ends, &n_ends, &cap, &x);
        else if (a->is_listed)
            send_scancel(S, a); /* a stop not sent yet (adopted, or scancel failed) */
    }
    if (rc) { /* out of memory: the same is found again at the next poll */
        for (int i = 0; i < n_ends; i++)
            ends[i].a->is_ending = 0;
    } else {
        apply_ends(S, ends, n_ends);
    }
    free(ends);
}

static void poll_free(struct demqd_slurm *S)
{
    for (int i = 0; i < S->n_calls; i++)
        free(S->calls[i]);
    free(S->calls);
    S->calls = NULL;
    S->n_calls = S->next_call = 0;
    free(S->poll_out);
    S->poll_out = NULL;
    S->n_poll_out = 0;
}

/* the poll is over: why it failed (the controller does not answer), or NULL */
static void poll_ended(struct demqd_slurm *S, const char *why)
{
    const double now = demqd_now();
    S->last_poll_ms = 1e3 * (now - S->poll_started);
    S->n_polls++;
    if (why) { /* unknown: nothing changes, nothing is resubmitted */
        if (S->reachable != 0) {
            S->unreachable_since = now;
            demqd_log(S->d, "Slurm does not answer (%s): %d attempt(s) unknown until it does", why,
                      S->n_a);
        }
        S->reachable = 0;
        snprintf(S->unreachable_msg, sizeof S->unreachable_msg, "%s", why);
    } else {
        if (S->reachable == 0)
            demqd_log(S->d, "Slurm answers again (it did not for %.0f s)",
                      now - S->unreachable_since);
        S->reachable = 1;
        S->polled_at = now;
        reconcile(S);
    }
    poll_free(S);
}

static int poll_call(struct demqd_slurm *S);

static int append_output(struct demqd_slurm *S, const struct demqd_child *c)
{
    char *b = realloc(S->poll_out, S->n_poll_out + c->n_out + 1);
    if (!b)
        return -ENOMEM;
    memcpy(b + S->n_poll_out, c->out, c->n_out + 1);
    S->poll_out = b;
    S->n_poll_out += c->n_out;
    return 0;
}

static void squeue_done(struct demqd_child *c)
{
    struct demqd_slurm *S = c->data;
    char why[512] = "";
    S->squeue = NULL;
    if (c->status != 0)
        why_failed(c, "squeue", why, sizeof why);
    else if (c->is_overflow || append_output(S, c))
        snprintf(why, sizeof why, "squeue's output does not fit in memory");
    else if (S->next_call < S->n_calls && poll_call(S))
        snprintf(why, sizeof why, "%.500s", S->d->errmsg);
    if (why[0] || S->next_call == S->n_calls)
        poll_ended(S, why[0] ? why : NULL);
    maybe_drained(S);
}

/* the next squeue of the poll: 0, or -1 if it could not start (the poll ends unknown) */
static int poll_call(struct demqd_slurm *S)
{
    struct demqd_args args;
    demqd_args_init(&args);
    demqd_arg(&args, "squeue");
    demqd_arg(&args, "-h");
    demqd_arg(&args, "-t");
    demqd_arg(&args, "all");
    demqd_argf(&args, "--user=%ld", (long)geteuid());
    demqd_arg(&args, S->calls[S->next_call++]);
    demqd_arg(&args, "-O");
    demqd_arg(&args, POLL_FIELDS);
    if (start_child(S, &args, SQUEUE_TIMEOUT_S, squeue_done, S, &S->squeue)) {
        demqd_log(S->d, "cannot poll Slurm: %s", S->d->errmsg);
        return -1;
    }
    S->n_squeue_calls++;
    return 0;
}

/* --name=N1,N2,... for every attempt in Slurm (sbatch answered, or adopted), NAMES_PER_CALL
 * names per call; the idle name alone when there is none */
static int build_calls(struct demqd_slurm *S)
{
    int n = 0;
    for (int i = 0; i < S->n_a; i++)
        n += !S->a[i]->is_submitting;
    int n_calls = n ? (n + NAMES_PER_CALL - 1) / NAMES_PER_CALL : 1;
    S->calls = calloc((size_t)n_calls, sizeof *S->calls);
    if (!S->calls)
        return -ENOMEM;
    S->n_calls = n_calls;
    S->poll_gen++;
    for (int c = 0, i = 0; c < n_calls; c++) {
        size_t cap = 32 + (size_t)(n < NAMES_PER_CALL ? n : NAMES_PER_CALL) * 65, len = 0;
        char *arg = S->calls[c] = malloc(cap);
        if (!arg)
            return -ENOMEM;
        len = (size_t)snprintf(arg, cap, "--name=%s", n ? "" : IDLE_NAME);
        for (int k = 0; i < S->n_a && k < NAMES_PER_CALL; i++) {
            struct sl_attempt *a = S->a[i];
            if (a->is_submitting)
                continue;
            a->poll_gen = S->poll_gen;
            len += (size_t)snprintf(arg + len, cap - len, "%s%s", k++ ? "," : "", a->name);
        }
    }
    return 0;
}

static void on_poll(uv_timer_t *t)
{
    struct demqd_slurm *S = t->data;
    if (S->calls || S->is_draining)
        return; /* the last poll still runs (a slow or unreachable controller) */
    S->poll_started = demqd_now();
    if (build_calls(S))
        poll_ended(S, "out of memory");
    else if (poll_call(S))
        poll_ended(S, S->d->errmsg);
}

/* ---- the executor's operations -------------------------------------------------------------- */

static void adopt_one(void *arg, const struct demqd_open_attempt *o)
{
    struct demqd_slurm *S = arg;
    struct sl_attempt *a =
        attempt_add(S, o->job_id, o->attempt_id, o->attempt_n, o->key, o->job_name);
    if (!a)
        return;
    a->slurm_id = o->slurm_job_id;
    snprintf(a->state, sizeof a->state, "%s", o->slurm_state);
    a->is_stopping = o->stop[0] != 0;
    if (!a->slurm_id)
        snprintf(a->submit_error, sizeof a->submit_error,
                 "the previous demqd died before sbatch answered");
}

/* Jobs in Slurm outlive the daemon: a new one takes over every open Slurm attempt (its name,
 * id, a stop asked for) and the first poll, right away, reconciles them with squeue and their
 * records. Nothing is resubmitted before that. */
static int slurm_adopt(struct demqd *d)
{
    struct demqd_slurm *S = calloc(1, sizeof *S);
    if (!S) {
        snprintf(d->errmsg, sizeof d->errmsg, "out of memory");
        return -ENOMEM;
    }
    S->d = d;
    S->reachable = -1;
    d->slurm = S;
    int n = demqd_db_open_attempts(d, "slurm", adopt_one, S);
    if (n < 0)
        return n;
    if (n != S->n_a) {
        snprintf(d->errmsg, sizeof d->errmsg, "out of memory adopting %d Slurm jobs", n);
        return -ENOMEM;
    }
    if (n)
        demqd_log(d, "recovery: %d attempt(s) in Slurm from a previous daemon: adopted", n);
    uv_timer_init(d->loop, &S->poll_timer);
    uv_timer_init(d->loop, &S->submit_timer);
    S->poll_timer.data = S->submit_timer.data = S;
    uv_timer_start(&S->poll_timer, on_poll, 1, (uint64_t)(d->cfg.slurm_poll_s * 1000.0));
    return 0;
}

/* The daemon stops: the Slurm jobs go on (the next daemon adopts them); the commands running
 * are waited for (forced: killed), then on_drained. */
static void slurm_drain(struct demqd *d, int is_forced)
{
    struct demqd_slurm *S = d->slurm;
    if (!S->is_draining)
        demqd_log(d, "%d attempt(s) stay in Slurm; the next demqd adopts them", S->n_a);
    S->is_draining = 1;
    uv_timer_stop(&S->poll_timer);
    uv_timer_stop(&S->submit_timer);
    for (struct demqd_child *c = S->children; is_forced && c; c = c->next)
        demqd_child_kill(c);
    maybe_drained(S);
}

static int slurm_n_running(struct demqd *d)
{
    return d->slurm ? d->slurm->n_a : 0;
}

static json_t *real_or_null(double t)
{
    return t > 0 ? json_real(t) : json_null();
}

static json_t *text_or_null(const char *s)
{
    return s && s[0] ? json_string(s) : json_null();
}

static void slurm_status(struct demqd *d, json_t *status)
{
    struct demqd_slurm *S = d->slurm;
    const struct demqd_config *c = &d->cfg;
    json_t *o = json_pack(
        "{s:o, s:o, s:o, s:o, s:i, s:i, s:f, s:f, s:I, s:I, s:I, s:o, s:o, s:o, s:o, s:o, s:o, "
        "s:s}",
        "reachable", S->reachable < 0 ? json_null() : json_boolean(S->reachable), "polled_at",
        real_or_null(S->polled_at), "unreachable_since",
        real_or_null(S->reachable == 0 ? S->unreachable_since : 0), "message",
        text_or_null(S->reachable == 0 ? S->unreachable_msg : NULL), "in_slurm", S->n_a, "max_jobs",
        c->slurm_max_jobs, "poll_interval_s", c->slurm_poll_s, "last_poll_ms", S->last_poll_ms,
        "polls", (json_int_t)S->n_polls, "squeue_calls", (json_int_t)S->n_squeue_calls,
        "sbatch_calls", (json_int_t)S->n_sbatch_calls, "sbatch_error",
        text_or_null(S->backoff_s > 0 ? S->sbatch_error : NULL), "sbatch_backoff_until",
        real_or_null(S->backoff_s > 0 ? S->backoff_until : 0), "partition",
        text_or_null(c->slurm_partition), "account", text_or_null(c->slurm_account), "qos",
        text_or_null(c->slurm_qos), "time", text_or_null(c->slurm_time), "wrapper",
        c->slurm_wrapper);
    json_object_set_new(status, "slurm", o ? o : json_null());
}

/* A job in Slurm while the controller does not answer: its state is unknown since then. */
static void slurm_annotate_job(struct demqd *d, json_t *job)
{
    struct demqd_slurm *S = d->slurm;
    json_t *sl = json_object_get(job, "slurm");
    const char *state = json_string_value(json_object_get(job, "state"));
    if (!json_is_object(sl) || !state || strcmp(state, "running"))
        return;
    json_object_set_new(sl, "polled_at", real_or_null(S->polled_at));
    if (S->reachable == 0) {
        json_object_set_new(sl, "unknown_since", json_real(S->unreachable_since));
        json_object_set_new(sl, "unknown_reason", json_string(S->unreachable_msg));
    }
}

const struct demqd_executor demqd_slurm_executor = {.name = "slurm",
                                                    .adopt = slurm_adopt,
                                                    .schedule = slurm_schedule,
                                                    .stop_job = slurm_stop_job,
                                                    .drain = slurm_drain,
                                                    .n_running = slurm_n_running,
                                                    .status = slurm_status,
                                                    .annotate_job = slurm_annotate_job};
