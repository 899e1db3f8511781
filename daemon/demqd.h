/* demqd.h - the daemon's shared state: one struct demqd owns the loop's handles, the database,
 * the workers and the configuration. Components: db.c (queue), exec.c (workers), http.c
 * (connections), api.c (routes), main.c (start, stop, recovery). */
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
    /* exec.c calls this when stopping and the last worker is gone (set by main.c) */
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
    long long job_id, attempt_id;
    int attempt_n;
    char key[DEMQ_KEY_LEN + 1];
    struct demq_job_params p; /* owned: demqd_claim_release() */
};
enum demqd_action { DEMQD_CANCEL, DEMQD_HOLD, DEMQD_RELEASE, DEMQD_RETRY, DEMQD_PRIORITY };
struct demqd_filter {
    const char *state, *sweep;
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
void demqd_claim_release(struct demqd_claim *c);
int demqd_db_claim(struct demqd *d, struct demqd_claim *c, long long resumed_from_step);
int demqd_db_attempt_started(struct demqd *d, long long attempt_id, long long pid,
                             long long resumed_from_step);
int demqd_db_progress(struct demqd *d, long long job_id, const char *json_line);
int demqd_db_finish(struct demqd *d, long long job_id, long long attempt_id, int exit_status,
                    int term_signal, const char *outcome_hint);
double demqd_db_next_eligible(struct demqd *d);
/* Every job the database says is running: stop_old(..., phase) is called for each open
 * attempt with phase 0 (signal a live worker of a previous daemon) and then phase 1 (wait for
 * it), so that several old workers checkpoint in parallel; then each attempt is closed as lost
 * and its job requeued (or cancelled/held). Returns the number of jobs requeued. */
int demqd_db_recover(struct demqd *d,
                     void (*stop_old)(struct demqd *d, long long pid, const char *host,
                                      const char *key, int phase));

/* exec.c: the local executor */
void demqd_exec_schedule(struct demqd *d);
void demqd_exec_stop(struct demqd *d, const char *key); /* SIGTERM, SIGKILL after grace */
void demqd_exec_stop_all(struct demqd *d);
void demqd_exec_kill_all(struct demqd *d);         /* SIGKILL, no grace */
int demqd_exec_worker_main(int argc, char **argv); /* demqd --exec-worker PPID -- ARGV */
/* Deletes jobs/<key> and everything in it, never following a symlink (renamed to
 * jobs/.purge-<key> first, so no half-deleted directory keeps the key's name). 0 if there is
 * none, else -errno with d->errmsg. */
int demqd_exec_purge(struct demqd *d, const char *key);
/* recovery: stop a worker left by a previous daemon (SIGTERM, SIGKILL after grace) */
void demqd_exec_stop_old(struct demqd *d, long long pid, const char *host, const char *key,
                         int phase);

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
