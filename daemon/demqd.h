/* demqd.h - the daemon's shared state: one struct demqd owns the loop's handles, the database,
 * the executor and the configuration. Components: db.c (queue), an executor (exec.c: local
 * workers; slurm.c: Slurm jobs, through child.c) chosen by main.c and reached only through
 * struct demqd_executor, jobdir.c and args.c (what both executors need of a job directory and
 * an engine's command line), http.c (connections), api.c (routes), sweep.c (large sweeps),
 * log.c, main.c (start, stop, recovery). No file calls into one that calls back into it:
 * upward calls are callbacks (on_drained, the executor's operations). */
#ifndef DEMQD_H
#define DEMQD_H

#include <jansson.h>
#include <sqlite3.h>
#include <stddef.h>
#include <sys/types.h>
#include <time.h>
#include <uv.h>

#include "contract.h"

#define DEMQD_VERSION "0.1.0"

struct demqd_worker;
struct demqd_later;
struct demqd_slurm;
struct demqd_executor;

struct demqd_config {
    char *state_dir;
    char *socket_path;
    char *engine;
    char *self_exe; /* this demqd, for --exec-worker */
    int workers;
    int max_attempts;
    double backoff_s;        /* first retry delay after a crash; doubles each time */
    double grace_s;          /* SIGTERM -> SIGKILL */
    size_t body_limit_bytes; /* larger request bodies: 413 */
    double progress_interval_s;
    double checkpoint_min_wall_s; /* passed to workers; < 0: the engine's default */
    double idle_timeout_s;        /* an API connection with nothing to read this long is closed */
    double request_timeout_s;     /* a request must arrive whole within this (else 408) */
    const char *executor;         /* "local" (default) or "slurm" */
    char *jobs_root;              /* --jobs-root, or NULL: as recorded, else STATE/jobs */
    /* the Slurm executor (schema/slurm.md) */
    const char *slurm_partition, *slurm_account, *slurm_qos, *slurm_time;
    double slurm_time_s;      /* --slurm-time in seconds, 0 if not given */
    int slurm_max_jobs;       /* demq attempts in Slurm at once */
    char **slurm_sbatch_args; /* --slurm-sbatch-arg, in order */
    int n_slurm_sbatch_args;
    char *slurm_wrapper;       /* demq-slurm-job */
    double slurm_poll_s;       /* one squeue per this */
    double slurm_exit_grace_s; /* ended or gone without a record: decided after this */
};

/* log.c: the daemon's log */
struct demqd_log {
    int fd;                    /* -1 until opened */
    unsigned long long n_lost; /* lines that could not be written since the last one that was */
    char path[4096];
};

#define DEMQD_N_STMTS 64

struct demqd {
    uv_loop_t *loop;
    struct demqd_config cfg;
    sqlite3 *db;
    const char *stmt_sql[DEMQD_N_STMTS]; /* db.c's statement cache */
    sqlite3_stmt *stmt[DEMQD_N_STMTS];
    char engine_version[64];
    char host[256];
    double started_at;
    struct demqd_log log;
    char jobs_dir[4096]; /* absolute: where the job directories are (--jobs-root) */
    const struct demqd_executor *ex;
    struct demqd_slurm *slurm; /* slurm.c's state, NULL with the local executor */
    /* the executor calls this when stopping and the last thing it waited for is gone */
    void (*on_drained)(struct demqd *d);
    uv_pipe_t server;
    dev_t socket_dev; /* the socket we bound (demqd_http_stop removes only that one) */
    ino_t socket_ino;
    struct timespec socket_ctime;
    uv_signal_t sigterm, sigint, sighup;
    uv_timer_t sched_timer;
    struct demqd_worker *workers; /* running, linked through next */
    int n_workers;
    int is_stopping;
    int n_recovered; /* jobs a previous daemon left running, requeued at start */
    int n_conns;
    char errmsg[512];
};

double demqd_now(void);
void demqd_log(struct demqd *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int demqd_log_open(struct demqd *d, const char *path); /* 0 or -errno; replaces the old fd */
int demqd_log_reopen(struct demqd *d);                 /* SIGHUP: the same path again */

/* db.c: the queue. A job's states (schema/queue.md); the names are what the database, the API
 * and the client show. */
enum demqd_state {
    DEMQD_QUEUED,
    DEMQD_RUNNING,
    DEMQD_SUCCEEDED,
    DEMQD_FAILED,
    DEMQD_CANCELLED,
    DEMQD_HELD,
    DEMQD_N_STATES
};
extern const char *const demqd_state_name[DEMQD_N_STATES];
/* A state's name, in any letter case: its enum value, or -1. */
int demqd_state_parse(const char *name);

struct demqd_claim {
    const char *executor;    /* in: the attempt's executor ("local", "slurm") */
    const char *name_prefix; /* in: the attempt gets the job name PREFIX KEY-N, or NULL */
    long long job_id, attempt_id;
    int attempt_n;
    char key[DEMQ_KEY_LEN + 1];
    char job_name[64];        /* "demq-KEY-N" with name_prefix "demq-", else "" */
    struct demq_job_params p; /* owned: demqd_claim_release() */
};
enum demqd_action { DEMQD_CANCEL, DEMQD_HOLD, DEMQD_RELEASE, DEMQD_RETRY, DEMQD_PRIORITY };
struct demqd_filter {
    const char *state, *sweep, *executor;
    const char *key_prefix; /* 1 to 16 lower-case hex digits, or NULL */
    int has_mu, has_gamma;
    double mu, gamma;
    long long after;
    int limit;
};

int demqd_db_open(struct demqd *d, const char *path);
void demqd_db_close(struct demqd *d);
int demqd_db_begin(struct demqd *d);
int demqd_db_commit(struct demqd *d);
void demqd_db_rollback(struct demqd *d);
int demqd_db_begin_batch(struct demqd *d, int is_durable); /* a commit that need not wait */
int demqd_db_commit_batch(struct demqd *d);
int demqd_db_submit(struct demqd *d, const struct demq_job_params *p, long long priority,
                    const char *sweep, char key[DEMQ_KEY_LEN + 1], int *is_created);
json_t *demqd_db_job(struct demqd *d, const char *key, int with_attempts);
json_t *demqd_db_list(struct demqd *d, const struct demqd_filter *f);
json_t *demqd_db_summary(struct demqd *d);
/* A succeeded, failed or cancelled job leaves the queue (its attempts and memberships with
 * it; a sweep left with no job goes too): 0, -ENOENT, or -EBUSY in any other state. Inside
 * the caller's transaction; the job directory is not touched. */
int demqd_db_remove(struct demqd *d, const char *key);
/* The finished jobs of a sweep that are in no other sweep are removed (keys appended to
 * removed), those also in another sweep only leave this one (*n_unlinked), unfinished ones
 * stay (*n_skipped); the sweep goes when it has no job left. -ENOENT: no such sweep. */
int demqd_db_remove_sweep(struct demqd *d, const char *name, json_t *removed, int *n_unlinked,
                          int *n_skipped);
int demqd_db_action(struct demqd *d, const char *key, enum demqd_action a, long long priority,
                    int *is_running);
/* Where an attempt starting now resumes (-1: not from there): the step of the newest shear
 * checkpoint on disk, or, if there is none, the DEM step of the jam checkpoint (its user block,
 * schema/checkpoint.md); both -1: from the start. */
struct demqd_resume {
    long long step, jam_step;
};
void demqd_claim_release(struct demqd_claim *c);
int demqd_db_claim(struct demqd *d, struct demqd_claim *c);
int demqd_db_attempt_started(struct demqd *d, long long attempt_id, long long pid,
                             struct demqd_resume from);
int demqd_db_progress(struct demqd *d, long long job_id, const char *json_line);
int demqd_db_finish(struct demqd *d, long long job_id, long long attempt_id, int exit_status,
                    int term_signal, const char *hint, const struct demqd_resume *now);
/* How an attempt ended, for demqd_db_end: the engine's exit status (-1: none known) or the
 * signal that killed it; hint names the ends without a status ("lost", "spawn-error",
 * "submit-error": refused by sbatch, retried at retry_at without a failure; "cancelled": ended
 * by the daemon's own scancel); error, if not NULL, is the job's last_error instead of the one
 * made from the status. */
struct demqd_end {
    int exit_status, term_signal;
    const char *hint, *error;
    double retry_at;
    /* the job directory's resume point at the end (demqd_jobdir_resume_point), NULL: not known.
     * An exit 75 is "checkpointed" only if it moved since the attempt started; else "stopped":
     * nothing was saved, the next attempt starts where this one did. */
    const struct demqd_resume *now;
};
int demqd_db_end(struct demqd *d, long long job_id, long long attempt_id,
                 const struct demqd_end *e);
/* the same inside the caller's transaction (the Slurm poll records many ends in one) */
int demqd_db_end_in(struct demqd *d, long long job_id, long long attempt_id,
                    const struct demqd_end *e);
double demqd_db_next_eligible(struct demqd *d);
/* Every job the database says is running: stop_old(..., phase) is called for each open
 * attempt with phase 0 (signal a live worker of a previous daemon) and then phase 1 (wait for
 * it), so that several old workers checkpoint in parallel; then each attempt is closed as lost
 * and its job requeued (or cancelled/held). Returns the number of jobs requeued. */
int demqd_db_recover(struct demqd *d,
                     void (*stop_old)(struct demqd *d, long long pid, const char *host,
                                      const char *key, int phase));

/* An attempt the database has open (ended_at NULL) for one executor. */
struct demqd_open_attempt {
    long long job_id, attempt_id, slurm_job_id; /* slurm_job_id 0: not known */
    int attempt_n;
    char key[DEMQ_KEY_LEN + 1];
    char job_name[64], slurm_state[32];
    char stop[16]; /* the job's stop_requested, or "" */
};
/* each(arg, a) for every open attempt of the executor: their number, or -errno */
int demqd_db_open_attempts(struct demqd *d, const char *executor,
                           void (*each)(void *arg, const struct demqd_open_attempt *a), void *arg);
/* What one squeue poll said of a Slurm attempt (NULL / -1 / 0: not known). */
struct demqd_slurm_seen {
    long long slurm_job_id;
    const char *state, *reason, *node;
    int restarts;
};
/* sbatch answered: the Slurm job's id, and where the job resumes (the checkpoints on disk when
 * sbatch ran) */
int demqd_db_slurm_submitted(struct demqd *d, long long attempt_id, long long slurm_job_id,
                             struct demqd_resume from);
int demqd_db_slurm_seen(struct demqd *d, long long attempt_id, const struct demqd_slurm_seen *s);
/* settings (name -> text) the state directory keeps: 0, -ENOENT if not set, or -errno */
int demqd_db_setting(struct demqd *d, const char *name, char *value, size_t n_value);
int demqd_db_set_setting(struct demqd *d, const char *name, const char *value);
int demqd_db_has_jobs(struct demqd *d); /* 1 if there is any job, 0, or -errno */

/* The executor: how attempts run. The rest of the daemon knows it only through these
 * operations (main.c picks one; api.c and sweep.c call schedule and stop_job). */
struct demqd_executor {
    const char *name; /* "local", "slurm": what the attempts' executor column says */
    /* Before the loop serves: take over what a previous daemon left running (the local one
     * stops and requeues old workers; Slurm's adopts its jobs) and set up handles. 0 or
     * -errno with d->errmsg. */
    int (*adopt)(struct demqd *d);
    /* Start queued jobs while there is room (after a submit, an end, a release...). */
    void (*schedule)(struct demqd *d);
    /* Cancel or hold of a running job (stop_requested is committed): ask it to checkpoint
     * and end; its end lands where db.c says. */
    void (*stop_job)(struct demqd *d, const char *key);
    /* The daemon stops (is_forced: a second signal): end or leave what runs, close handles,
     * then call d->on_drained (possibly from within). */
    void (*drain)(struct demqd *d, int is_forced);
    int (*n_running)(struct demqd *d);
    /* The executor's fields of /v1/status, and what it knows of a job that the database does
     * not (Slurm: the controller unreachable since when); both may add nothing. */
    void (*status)(struct demqd *d, json_t *status);
    void (*annotate_job)(struct demqd *d, json_t *job);
};
extern const struct demqd_executor demqd_local_executor; /* exec.c */
extern const struct demqd_executor demqd_slurm_executor; /* slurm.c */

/* exec.c: the local executor's other entry point */
int demqd_exec_worker_main(int argc, char **argv); /* demqd --exec-worker PPID -- ARGV */

/* jobdir.c: job directories under d->jobs_dir, made and opened without following a symlink
 * (a job directory swapped for a link elsewhere fails its attempt). */
/* JOBS/KEY/ and JOBS/KEY/attempts/ made (0755) if missing, and if log_attempt_n > 0 that
 * attempt's log opened for appending: its descriptor (else 0), or -errno with d->errmsg. dir
 * gets the job directory's path. */
int demqd_jobdir_make(struct demqd *d, const char *key, int log_attempt_n, char *dir, size_t n_dir);
/* JOBS/KEY/NAME (NAME: a file, or DIR/FILE) opened read-only: a descriptor or -errno */
int demqd_jobdir_open(struct demqd *d, const char *key, const char *name);
struct demqd_resume demqd_jobdir_resume_point(const char *job_dir);
/* the same for JOBS/KEY */
struct demqd_resume demqd_jobdir_resume_of(struct demqd *d, const char *key);
/* Deletes JOBS/KEY and everything in it, never following a symlink (renamed to
 * JOBS/.purge-KEY first, so no half-deleted directory keeps the key's name). 0 if there is
 * none, else -errno with d->errmsg. */
int demqd_jobdir_purge(struct demqd *d, const char *key);

/* args.c: a command line being built (execv's argv and the text it points into) */
#define DEMQD_ARGS_MAX 160
struct demqd_args {
    char *argv[DEMQD_ARGS_MAX + 1];
    int n, is_full;
    size_t n_text;
    char text[16384];
};
void demqd_args_init(struct demqd_args *a);
void demqd_arg(struct demqd_args *a, const char *s); /* s must outlive a */
void demqd_argf(struct demqd_args *a, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* What follows `ENGINE run --job-dir DIR` for every executor: the job's whole parameter set,
 * then the options every attempt gets (--progress-interval, --checkpoint-min-wall) */
void demqd_args_job(struct demqd *d, struct demqd_args *a, const struct demqd_claim *c);

/* recover.c: jobs a previous daemon left running on this machine (local workers; Slurm's are
 * the Slurm executor's): live old workers are stopped (they checkpoint), every such job is
 * requeued. The number requeued, or -errno with d->errmsg. */
int demqd_recover_local(struct demqd *d);

/* sweep.c: a sweep's points inserted in chunks between other requests */
struct demqd_grid {
    json_t *axis[3]; /* mu, gamma, seeds (references held) */
    char name[128];
    long long priority;
    struct demq_job_params base; /* mu, gamma and seed are set per point */
};
struct demqd_grid *demqd_grid_create(void);
void demqd_grid_free(struct demqd_grid *g);
/* Takes g (validated) and answers through later when every point is in the queue. */
int demqd_sweep_start(struct demqd *d, struct demqd_grid *g, const struct demqd_later *later);

/* http.c and api.c */
int demqd_http_start(struct demqd *d);
void demqd_http_stop(struct demqd *d);
/* A request whose answer comes later (a large sweep is inserted in chunks between other
 * requests): the route returns DEMQD_API_LATER and calls answer(ctx, status, body) once,
 * exactly once, from a later loop iteration; http.c keeps the connection (and the order of its
 * answers) until then, even if the client has gone. */
#define DEMQD_API_LATER 0
struct demqd_later {
    void (*answer)(void *ctx, int status, char *body); /* takes the body (malloc'ed) */
    void *ctx;
};
/* Route one request: its status and body (caller frees), or DEMQD_API_LATER. */
int demqd_api_handle(struct demqd *d, const char *method, const char *url, const char *body,
                     size_t n_body, char **response, const struct demqd_later *later);

#endif
