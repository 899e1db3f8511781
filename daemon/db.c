/* db.c - the job queue in SQLite (schema/queue.md). Owns every state change of a job; does not
 * start processes or know about HTTP.
 *
 * The job state machine (ARCHITECTURE.md):
 *
 *             claim                exit 0
 *   queued ----------> running ------------> succeeded
 *    ^  ^ \              | | \   exit 64/65, or a crash after max_attempts
 *    |  |  \ hold        | |  `------------------------------------------> failed
 *    |  |   `-> held     | |  crash (signal, other exit): failures+1,      |
 *    |  |  release |     | |  next_eligible = now + backoff 2^(failures-1)  | retry
 *    |  `----------+-----' `- exit 75 (checkpointed), or lost in a daemon   |
 *    |    (queued again)       crash: no failure counted                    |
 *    `----------------------------------------------------------------------'  (also cancelled)
 *
 * Cancel or hold of a running job only records stop_requested; the worker is asked to stop
 * (SIGTERM: it checkpoints and exits 75) and the exit then lands in cancelled or held. Because
 * the request is in the database, a daemon crash in between does not lose it (demqd_db_recover).
 * A job is running in the database exactly while one attempt row of it has ended_at NULL.
 *
 * Every write is a transaction (BEGIN IMMEDIATE); WAL with synchronous=FULL makes each commit
 * durable before the daemon acts on it. Statements are prepared per call with bound parameters. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "demqd.h"
#include "fault.h"
#include "migrations.h"

static int db_fail(struct demqd *d, const char *what)
{
    snprintf(d->errmsg, sizeof d->errmsg, "database: %s: %s", what, sqlite3_errmsg(d->db));
    return -EIO;
}

/* the failure point of a prepare (DEMQ_FAULTS builds): said as such, since SQLite has no error */
static int prepare_fault(struct demqd *d)
{
    int err = DEMQ_FAULT_POINT("db.prepare");
    if (err)
        snprintf(d->errmsg, sizeof d->errmsg, "database: prepare: %s (fault point)", strerror(err));
    return err;
}

/* A statement compiled for this call only (SQL built at run time): done() finalizes it. */
static sqlite3_stmt *prep_once(struct demqd *d, const char *sql)
{
    sqlite3_stmt *st = NULL;
    if (prepare_fault(d))
        return NULL;
    if (sqlite3_prepare_v2(d->db, sql, -1, &st, NULL)) {
        db_fail(d, "prepare");
        return NULL;
    }
    return st;
}

/* The statement of a string literal, compiled once and kept (a sweep submits 10^5 jobs with
 * the same few statements): the cache is keyed by the literal's address, and a statement still
 * in use (stepping, in a loop that calls prep again) is not handed out twice. done() resets
 * it for the next use. */
static sqlite3_stmt *prep(struct demqd *d, const char *sql)
{
    int free_slot = -1;
    for (int i = 0; i < DEMQD_N_STMTS; i++) {
        if (d->stmt_sql[i] == sql && !sqlite3_stmt_busy(d->stmt[i]))
            return d->stmt[i];
        if (!d->stmt_sql[i] && free_slot < 0)
            free_slot = i;
    }
    if (free_slot < 0)
        return prep_once(d, sql);
    sqlite3_stmt *st = NULL;
    if (prepare_fault(d))
        return NULL;
    if (sqlite3_prepare_v3(d->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &st, NULL)) {
        db_fail(d, "prepare");
        return NULL;
    }
    d->stmt_sql[free_slot] = sql;
    d->stmt[free_slot] = st;
    return st;
}

static void done(struct demqd *d, sqlite3_stmt *st)
{
    for (int i = 0; i < DEMQD_N_STMTS; i++)
        if (d->stmt[i] == st && d->stmt_sql[i]) {
            sqlite3_reset(st);
            sqlite3_clear_bindings(st);
            return;
        }
    sqlite3_finalize(st);
}

/* sqlite3_step with a retry loop on top of the busy timeout (another process may hold a read
 * lock during a checkpoint of the WAL). */
static int step(sqlite3_stmt *st)
{
    int rc, err = DEMQ_FAULT_POINT("db.step");
    if (err)
        return err == ENOSPC ? SQLITE_FULL : SQLITE_IOERR;
    for (int i = 0; i < 50; i++) {
        rc = sqlite3_step(st);
        if (rc != SQLITE_BUSY && rc != SQLITE_LOCKED)
            return rc;
        sqlite3_reset(st);
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    return rc;
}

static int exec_sql(struct demqd *d, const char *sql)
{
    char *msg = NULL;
    if (!strcmp(sql, "COMMIT") && DEMQ_FAULT_POINT("db.commit")) {
        snprintf(d->errmsg, sizeof d->errmsg, "database: commit: disk I/O error (fault point)");
        return -EIO;
    }
    for (int i = 0; i < 50; i++) {
        int rc = sqlite3_exec(d->db, sql, NULL, NULL, &msg);
        if (rc == SQLITE_OK)
            return 0;
        if (rc != SQLITE_BUSY) {
            snprintf(d->errmsg, sizeof d->errmsg, "database: %s", msg ? msg : "error");
            sqlite3_free(msg);
            return -EIO;
        }
        sqlite3_free(msg);
        msg = NULL;
    }
    snprintf(d->errmsg, sizeof d->errmsg, "database: busy");
    return -EBUSY;
}

int demqd_db_begin(struct demqd *d)
{
    return exec_sql(d, "BEGIN IMMEDIATE");
}

int demqd_db_commit(struct demqd *d)
{
    return exec_sql(d, "COMMIT");
}

/* The chunks of a sweep (sweep.c) are committed without waiting for the disk (WAL with
 * synchronous=NORMAL: consistent after a crash, but the last commits may be lost on a power
 * cut); nobody has been told about them yet. The last chunk is committed durably (FULL), and
 * its fsync of the write-ahead log makes every earlier chunk durable with it: the client is
 * answered only after that. A waited-for fsync costs 10-30 ms on these disks: one per chunk
 * would stall the loop for as long. */
int demqd_db_begin_batch(struct demqd *d, int is_durable)
{
    int rc = is_durable ? 0 : exec_sql(d, "PRAGMA synchronous = NORMAL");
    return rc ? rc : demqd_db_begin(d);
}

int demqd_db_commit_batch(struct demqd *d)
{
    int rc = demqd_db_commit(d), rc2 = exec_sql(d, "PRAGMA synchronous = FULL");
    return rc ? rc : rc2;
}

void demqd_db_rollback(struct demqd *d)
{
    if (!sqlite3_get_autocommit(d->db))
        sqlite3_exec(d->db, "ROLLBACK", NULL, NULL, NULL);
    sqlite3_exec(d->db, "PRAGMA synchronous = FULL", NULL, NULL, NULL);
}

/* Run one statement that returns no rows. */
static int run(struct demqd *d, sqlite3_stmt *st)
{
    if (!st)
        return -EIO;
    int rc = step(st) == SQLITE_DONE ? 0 : db_fail(d, "step");
    done(d, st);
    return rc;
}

static int migrate(struct demqd *d)
{
    sqlite3_stmt *st = prep(d, "PRAGMA user_version");
    if (!st)
        return -EIO;
    int version = step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
    done(d, st);
    if (version < 0)
        return db_fail(d, "user_version");
    int n = (int)(sizeof demqd_migrations / sizeof demqd_migrations[0]);
    if (version > n) {
        snprintf(d->errmsg, sizeof d->errmsg,
                 "database schema version %d is newer than this demqd (%d)", version, n);
        return -EPROTO;
    }
    for (int v = version; v < n; v++) {
        char set[64];
        snprintf(set, sizeof set, "PRAGMA user_version = %d", v + 1);
        int rc = demqd_db_begin(d);
        if (!rc)
            rc = exec_sql(d, demqd_migrations[v]);
        if (!rc)
            rc = exec_sql(d, set);
        if (!rc)
            rc = demqd_db_commit(d);
        if (rc) {
            demqd_db_rollback(d);
            return rc;
        }
    }
    return 0;
}

int demqd_db_open(struct demqd *d, const char *path)
{
    int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
    if (sqlite3_open_v2(path, &d->db, flags, NULL) != SQLITE_OK)
        return d->db ? db_fail(d, path) : -ENOMEM;
    sqlite3_busy_timeout(d->db, 5000);
    sqlite3_stmt *st = prep(d, "PRAGMA journal_mode = WAL");
    if (!st)
        return -EIO;
    int is_wal = step(st) == SQLITE_ROW && !strcmp((const char *)sqlite3_column_text(st, 0), "wal");
    done(d, st);
    if (!is_wal) {
        snprintf(d->errmsg, sizeof d->errmsg, "database '%s': cannot use WAL mode", path);
        return -EIO;
    }
    int rc = exec_sql(d, "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON");
    return rc ? rc : migrate(d);
}

void demqd_db_close(struct demqd *d)
{
    for (int i = 0; i < DEMQD_N_STMTS; i++) {
        sqlite3_finalize(d->stmt[i]);
        d->stmt[i] = NULL;
        d->stmt_sql[i] = NULL;
    }
    if (d->db)
        sqlite3_close(d->db);
    d->db = NULL;
}

static void bind_text_or_null(sqlite3_stmt *st, int i, const char *s)
{
    if (s && s[0])
        sqlite3_bind_text(st, i, s, -1, SQLITE_TRANSIENT);
    else
        sqlite3_bind_null(st, i);
}

static int find_job(struct demqd *d, const char *key, long long *id, char **canonical)
{
    sqlite3_stmt *st = prep(d, "SELECT id, canonical FROM jobs WHERE key = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    int rc = step(st);
    if (rc == SQLITE_ROW) {
        *id = sqlite3_column_int64(st, 0);
        if (canonical)
            *canonical = strdup((const char *)sqlite3_column_text(st, 1));
        rc = 0;
    } else {
        rc = rc == SQLITE_DONE ? -ENOENT : db_fail(d, "find job");
    }
    done(d, st);
    return rc;
}

static int insert_job(struct demqd *d, const struct demq_job_params *p, const char *key,
                      const char *canonical, long long priority, long long *id)
{
    sqlite3_stmt *st =
        prep(d, "INSERT INTO jobs (key, canonical, engine_version, mu, gamma, seed, n, pressure, "
                "inertial_number, cycles, strain, hires_cycles, packing, priority, created_at, "
                "updated_at) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    if (!st)
        return -EIO;
    double now = demqd_now();
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, canonical, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, d->engine_version, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 4, p->mu);
    sqlite3_bind_double(st, 5, p->gamma);
    sqlite3_bind_int64(st, 6, (sqlite3_int64)p->seed);
    sqlite3_bind_int64(st, 7, (sqlite3_int64)p->n);
    sqlite3_bind_double(st, 8, p->pressure);
    sqlite3_bind_double(st, 9, p->inertial_number);
    if (p->cycles) {
        sqlite3_bind_int64(st, 10, (sqlite3_int64)p->cycles);
        sqlite3_bind_null(st, 11);
    } else {
        sqlite3_bind_null(st, 10);
        sqlite3_bind_double(st, 11, p->strain);
    }
    bind_text_or_null(st, 12, p->hires_text);
    bind_text_or_null(st, 13, p->packing);
    sqlite3_bind_int64(st, 14, priority);
    sqlite3_bind_double(st, 15, now);
    sqlite3_bind_double(st, 16, now);
    int rc = run(d, st);
    if (!rc)
        *id = sqlite3_last_insert_rowid(d->db);
    return rc;
}

static int add_to_sweep(struct demqd *d, const char *sweep, long long job_id)
{
    sqlite3_stmt *st = prep(d, "INSERT OR IGNORE INTO sweeps (name, created_at) VALUES (?, ?)");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, sweep, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 2, demqd_now());
    int rc = run(d, st);
    if (rc)
        return rc;
    st = prep(d, "INSERT OR IGNORE INTO sweep_jobs (sweep_id, job_id) "
                 "SELECT id, ? FROM sweeps WHERE name = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, job_id);
    sqlite3_bind_text(st, 2, sweep, -1, SQLITE_STATIC);
    return run(d, st);
}

/* Inside the caller's transaction. The same canonical parameters give the same key: the
 * existing job is returned, its priority untouched. */
int demqd_db_submit(struct demqd *d, const struct demq_job_params *p, long long priority,
                    const char *sweep, char key[DEMQ_KEY_LEN + 1], int *is_created)
{
    char *canonical = demq_job_params_canonical(p, d->engine_version), *old = NULL;
    if (!canonical)
        return -ENOMEM;
    demq_job_params_key(canonical, key);
    long long id = 0;
    int rc = find_job(d, key, &id, &old);
    *is_created = rc == -ENOENT;
    if (rc == -ENOENT)
        rc = insert_job(d, p, key, canonical, priority, &id);
    else if (!rc && strcmp(old, canonical)) {
        snprintf(d->errmsg, sizeof d->errmsg, "key %s: hash collision between '%s' and '%s'", key,
                 old, canonical);
        rc = -EEXIST;
    }
    if (!rc && sweep && sweep[0])
        rc = add_to_sweep(d, sweep, id);
    free(old);
    free(canonical);
    return rc;
}

/* A job's columns, and its last attempt's Slurm columns (NULL for a local one or none) */
#define JOB_COLS                                                                                   \
    "j.id, j.key, j.state, j.engine_version, j.mu, j.gamma, j.seed, j.n, j.pressure, "             \
    "j.inertial_number, j.cycles, j.strain, j.hires_cycles, j.packing, j.priority, j.attempts, "   \
    "j.failures, j.next_eligible, j.last_error, j.progress, j.created_at, j.updated_at, "          \
    "j.stop_requested, j.executor, a.slurm_job_id, a.slurm_job_name, a.slurm_node, "               \
    "a.slurm_state, a.slurm_reason, a.slurm_restarts"
#define JOB_FROM " FROM jobs j LEFT JOIN attempts a ON a.job_id = j.id AND a.n = j.attempts"
#define N_JOB_COLS 24 /* the job's own, before the attempt's */

static json_t *col_json(sqlite3_stmt *st, int i)
{
    switch (sqlite3_column_type(st, i)) {
    case SQLITE_INTEGER:
        return json_integer(sqlite3_column_int64(st, i));
    case SQLITE_FLOAT:
        return json_real(sqlite3_column_double(st, i));
    case SQLITE_TEXT:
        return json_string((const char *)sqlite3_column_text(st, i));
    default:
        return json_null();
    }
}

/* {"job_id", "job_name", "node", "state", "reason", "restarts"} of the last attempt in Slurm,
 * or null (schema/api.md) */
static json_t *slurm_of(sqlite3_stmt *st, int col)
{
    static const char *const names[] = {"job_id", "job_name", "node",
                                        "state",  "reason",   "restarts"};
    if (sqlite3_column_type(st, col + 1) == SQLITE_NULL)
        return json_null();
    json_t *o = json_object();
    for (int i = 0; o && i < 6; i++)
        json_object_set_new(o, names[i], col_json(st, col + i));
    return o;
}

static json_t *job_row(struct demqd *d, sqlite3_stmt *st)
{
    static const char *const names[N_JOB_COLS] = {"id",
                                                  "key",
                                                  "state",
                                                  "engine_version",
                                                  "mu",
                                                  "gamma",
                                                  "seed",
                                                  "n",
                                                  "pressure",
                                                  "inertial_number",
                                                  "cycles",
                                                  "strain",
                                                  "hires_cycles",
                                                  "packing",
                                                  "priority",
                                                  "attempts",
                                                  "failures",
                                                  "next_eligible",
                                                  "last_error",
                                                  "progress",
                                                  "created_at",
                                                  "updated_at",
                                                  "stop_requested",
                                                  "executor"};
    json_t *o = json_object();
    for (int i = 0; o && i < N_JOB_COLS; i++) {
        json_t *v = col_json(st, i);
        if (!strcmp(names[i], "progress") && json_is_string(v)) {
            json_t *pj = json_loads(json_string_value(v), 0, NULL);
            json_decref(v);
            v = pj ? pj : json_null();
        }
        json_object_set_new(o, names[i], v);
    }
    char dir[4096];
    if (o &&
        !demq_path_join(dir, sizeof dir, d->jobs_dir, (const char *)sqlite3_column_text(st, 1)))
        json_object_set_new(o, "dir", json_string(dir));
    if (o)
        json_object_set_new(o, "slurm", slurm_of(st, N_JOB_COLS));
    return o;
}

static json_t *job_attempts(struct demqd *d, long long job_id)
{
    sqlite3_stmt *st =
        prep(d, "SELECT n, started_at, ended_at, pid, host, resumed_from_step, "
                "resumed_from_jam_step, exit_status, term_signal, outcome, executor, slurm_job_id, "
                "slurm_job_name, slurm_node, slurm_state, slurm_reason, slurm_restarts FROM "
                "attempts WHERE job_id = ? ORDER BY n");
    if (!st)
        return NULL;
    static const char *const names[] = {"n",
                                        "started_at",
                                        "ended_at",
                                        "pid",
                                        "host",
                                        "resumed_from_step",
                                        "resumed_from_jam_step",
                                        "exit_status",
                                        "term_signal",
                                        "outcome",
                                        "executor"};
    const int n_names = (int)(sizeof names / sizeof names[0]);
    sqlite3_bind_int64(st, 1, job_id);
    json_t *a = json_array();
    while (a && step(st) == SQLITE_ROW) {
        json_t *o = json_object();
        for (int i = 0; i < n_names; i++)
            json_object_set_new(o, names[i], col_json(st, i));
        json_object_set_new(o, "slurm", slurm_of(st, n_names));
        json_array_append_new(a, o);
    }
    done(d, st);
    return a;
}

static json_t *job_sweeps(struct demqd *d, long long job_id)
{
    sqlite3_stmt *st = prep(d, "SELECT s.name FROM sweeps s JOIN sweep_jobs j ON j.sweep_id = "
                               "s.id WHERE j.job_id = ? ORDER BY s.name");
    if (!st)
        return NULL;
    sqlite3_bind_int64(st, 1, job_id);
    json_t *a = json_array();
    while (a && step(st) == SQLITE_ROW)
        json_array_append_new(a, json_string((const char *)sqlite3_column_text(st, 0)));
    done(d, st);
    return a;
}

json_t *demqd_db_job(struct demqd *d, const char *key, int with_attempts)
{
    sqlite3_stmt *st = prep(d, "SELECT " JOB_COLS JOB_FROM " WHERE j.key = ?");
    if (!st)
        return NULL;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    json_t *o = NULL;
    int rc = step(st);
    if (rc == SQLITE_ROW)
        o = job_row(d, st);
    else if (rc == SQLITE_DONE)
        snprintf(d->errmsg, sizeof d->errmsg, "no job '%s'", key);
    else
        db_fail(d, "show job");
    done(d, st);
    if (o && with_attempts) {
        long long id = json_integer_value(json_object_get(o, "id"));
        json_object_set_new(o, "attempts_list", job_attempts(d, id));
        json_object_set_new(o, "sweeps", job_sweeps(d, id));
    }
    return o;
}

/* the sweeps of the job in the list's row: a job's sweeps, comma-separated (names have none) */
#define LIST_SWEEPS                                                                                \
    ", (SELECT group_concat(name, ',') FROM (SELECT s.name FROM sweep_jobs sj JOIN sweeps s ON "   \
    "s.id = sj.sweep_id WHERE sj.job_id = j.id ORDER BY s.name))"
#define LIST_SWEEPS_COL (N_JOB_COLS + 6) /* after the attempt's Slurm columns of JOB_COLS */

static json_t *split_names(const char *csv)
{
    json_t *a = json_array();
    for (const char *p = csv; a && p && *p;) {
        size_t n = strcspn(p, ",");
        json_array_append_new(a, json_stringn(p, n));
        p += n + (p[n] == ',');
    }
    return a;
}

/* The keys starting with prefix: key >= prefix and key < prefix with its last digit one more */
static void bind_prefix(sqlite3_stmt *st, const char *prefix)
{
    char hi[DEMQ_KEY_LEN + 1];
    size_t n = strlen(prefix);
    snprintf(hi, sizeof hi, "%s", prefix);
    hi[n - 1]++;
    sqlite3_bind_text(st, 7, prefix, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 8, hi, -1, SQLITE_TRANSIENT);
}

json_t *demqd_db_list(struct demqd *d, const struct demqd_filter *f)
{
    char sql[2048] = "SELECT " JOB_COLS LIST_SWEEPS JOB_FROM " WHERE j.id > ?1";
    if (f->key_prefix)
        strcat(sql, " AND j.key >= ?7 AND j.key < ?8");
    if (f->state)
        strcat(sql, " AND j.state = ?2");
    if (f->sweep)
        strcat(sql, " AND j.id IN (SELECT sj.job_id FROM sweep_jobs sj JOIN sweeps s ON s.id = "
                    "sj.sweep_id WHERE s.name = ?3)");
    if (f->has_mu)
        strcat(sql, " AND j.mu = ?4");
    if (f->has_gamma)
        strcat(sql, " AND j.gamma = ?5");
    if (f->executor)
        strcat(sql, " AND j.executor = ?9");
    strcat(sql, " ORDER BY j.id LIMIT ?6");
    sqlite3_stmt *st = prep_once(d, sql);
    if (!st)
        return NULL;
    sqlite3_bind_int64(st, 1, f->after);
    if (f->state)
        sqlite3_bind_text(st, 2, f->state, -1, SQLITE_STATIC);
    if (f->sweep)
        sqlite3_bind_text(st, 3, f->sweep, -1, SQLITE_STATIC);
    if (f->has_mu)
        sqlite3_bind_double(st, 4, f->mu);
    if (f->has_gamma)
        sqlite3_bind_double(st, 5, f->gamma);
    sqlite3_bind_int(st, 6, f->limit + 1);
    if (f->executor)
        sqlite3_bind_text(st, 9, f->executor, -1, SQLITE_STATIC);
    if (f->key_prefix)
        bind_prefix(st, f->key_prefix);
    json_t *jobs = json_array();
    int rc, n = 0;
    long long last = 0;
    while ((rc = step(st)) == SQLITE_ROW && n < f->limit) {
        json_t *o = job_row(d, st);
        json_object_set_new(o, "sweeps",
                            split_names((const char *)sqlite3_column_text(st, LIST_SWEEPS_COL)));
        last = sqlite3_column_int64(st, 0);
        json_array_append_new(jobs, o);
        n++;
    }
    int has_more = rc == SQLITE_ROW;
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
        db_fail(d, "list");
        json_decref(jobs);
        jobs = NULL;
    }
    done(d, st);
    if (!jobs)
        return NULL;
    return json_pack("{s:o, s:o}", "jobs", jobs, "next",
                     has_more ? json_integer(last) : json_null());
}

const char *const demqd_state_name[DEMQD_N_STATES] = {"queued", "running",   "succeeded",
                                                      "failed", "cancelled", "held"};

int demqd_state_parse(const char *name)
{
    for (int i = 0; i < DEMQD_N_STATES; i++)
        if (!strcasecmp(name, demqd_state_name[i]))
            return i;
    return -1;
}

static json_t *state_counts(void)
{
    json_t *c = json_object();
    for (int i = 0; c && i < DEMQD_N_STATES; i++)
        json_object_set_new(c, demqd_state_name[i], json_integer(0));
    if (c)
        json_object_set_new(c, "total", json_integer(0));
    return c;
}

static void count_add(json_t *counts, const char *state, long long n)
{
    json_object_set_new(counts, state,
                        json_integer(json_integer_value(json_object_get(counts, state)) + n));
    json_object_set_new(counts, "total",
                        json_integer(json_integer_value(json_object_get(counts, "total")) + n));
}

/* Adds the rows of st (state, count) or (sweep, state, count) to the counts. */
static int add_counts(struct demqd *d, sqlite3_stmt *st, json_t *states, json_t *sweeps)
{
    if (!st)
        return -EIO;
    int rc;
    while ((rc = step(st)) == SQLITE_ROW) {
        json_t *c = states;
        int col = 0;
        if (sweeps) {
            const char *name = (const char *)sqlite3_column_text(st, col++);
            if (!(c = json_object_get(sweeps, name)))
                json_object_set_new(sweeps, name, c = state_counts());
        }
        count_add(c, (const char *)sqlite3_column_text(st, col), sqlite3_column_int64(st, col + 1));
    }
    done(d, st);
    return rc == SQLITE_DONE ? 0 : db_fail(d, "summary");
}

json_t *demqd_db_summary(struct demqd *d)
{
    json_t *states = state_counts(), *sweeps = json_object();
    int rc =
        add_counts(d, prep(d, "SELECT state, count(*) FROM jobs GROUP BY state"), states, NULL);
    if (!rc)
        rc = add_counts(d,
                        prep(d, "SELECT s.name, j.state, count(*) FROM sweeps s JOIN sweep_jobs "
                                "sj ON sj.sweep_id = s.id JOIN jobs j ON j.id = sj.job_id GROUP "
                                "BY s.name, j.state"),
                        NULL, sweeps);
    if (rc) {
        json_decref(states);
        json_decref(sweeps);
        return NULL;
    }
    return json_pack("{s:o, s:o}", "states", states, "sweeps", sweeps);
}

static int job_state(struct demqd *d, const char *key, long long *id, enum demqd_state *state,
                     char stop[16])
{
    sqlite3_stmt *st = prep(d, "SELECT id, state, coalesce(stop_requested, '') FROM jobs "
                               "WHERE key = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    int rc = step(st);
    if (rc == SQLITE_ROW) {
        *id = sqlite3_column_int64(st, 0);
        int s = demqd_state_parse((const char *)sqlite3_column_text(st, 1));
        snprintf(stop, 16, "%s", (const char *)sqlite3_column_text(st, 2));
        *state = (enum demqd_state)s;
        rc = s < 0 ? db_fail(d, "a job in an unknown state") : 0;
    } else if (rc == SQLITE_DONE) {
        snprintf(d->errmsg, sizeof d->errmsg, "no job '%s'", key);
        rc = -ENOENT;
    } else {
        rc = db_fail(d, "job state");
    }
    done(d, st);
    return rc;
}

static int set_state(struct demqd *d, long long id, enum demqd_state state, const char *stop)
{
    sqlite3_stmt *st = prep(d, "UPDATE jobs SET state = ?, stop_requested = ?, updated_at = ? "
                               "WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, demqd_state_name[state], -1, SQLITE_STATIC);
    bind_text_or_null(st, 2, stop);
    sqlite3_bind_double(st, 3, demqd_now());
    sqlite3_bind_int64(st, 4, id);
    return run(d, st);
}

static int conflict(struct demqd *d, const char *what, const char *key, enum demqd_state state)
{
    snprintf(d->errmsg, sizeof d->errmsg, "cannot %s job '%s': it is %s", what, key,
             demqd_state_name[state]);
    return -EBUSY;
}

static int set_priority(struct demqd *d, long long id, long long priority)
{
    sqlite3_stmt *st = prep(d, "UPDATE jobs SET priority = ?, updated_at = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, priority);
    sqlite3_bind_double(st, 2, demqd_now());
    sqlite3_bind_int64(st, 3, id);
    return run(d, st);
}

static int requeue_failed(struct demqd *d, long long id)
{
    sqlite3_stmt *st = prep(d, "UPDATE jobs SET state = 'queued', failures = 0, next_eligible "
                               "= 0, last_error = NULL, updated_at = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_double(st, 1, demqd_now());
    sqlite3_bind_int64(st, 2, id);
    return run(d, st);
}

/* ---- removal: a finished job leaves the queue (schema/api.md, DELETE) -------------------- */

static int is_finished(enum demqd_state s)
{
    return s == DEMQD_SUCCEEDED || s == DEMQD_FAILED || s == DEMQD_CANCELLED;
}

static int delete_job_row(struct demqd *d, long long id)
{
    sqlite3_stmt *st = prep(d, "DELETE FROM jobs WHERE id = ?"); /* attempts, sweep_jobs cascade */
    if (st)
        sqlite3_bind_int64(st, 1, id);
    return run(d, st);
}

/* a sweep lives while it has jobs */
static int drop_empty_sweeps(struct demqd *d)
{
    return run(d, prep(d, "DELETE FROM sweeps WHERE id NOT IN (SELECT sweep_id FROM sweep_jobs)"));
}

int demqd_db_remove(struct demqd *d, const char *key)
{
    long long id;
    enum demqd_state state;
    char stop[16];
    int rc = job_state(d, key, &id, &state, stop);
    if (rc)
        return rc;
    if (!is_finished(state)) {
        snprintf(d->errmsg, sizeof d->errmsg,
                 "cannot remove job '%s': it is %s (only succeeded, failed or cancelled jobs "
                 "are removed)",
                 key, demqd_state_name[state]);
        return -EBUSY;
    }
    rc = delete_job_row(d, id);
    return rc ? rc : drop_empty_sweeps(d);
}

struct member {
    long long id;
    char key[DEMQ_KEY_LEN + 1];
    int state, n_other_sweeps;
};

/* the jobs of sweep `sweep_id`, read before any is changed */
static int sweep_members(struct demqd *d, long long sweep_id, struct member **out, int *n_out)
{
    sqlite3_stmt *st = prep(d, "SELECT j.id, j.key, j.state, (SELECT count(*) FROM sweep_jobs o "
                               "WHERE o.job_id = j.id AND o.sweep_id != ?1) FROM sweep_jobs sj "
                               "JOIN jobs j ON j.id = sj.job_id WHERE sj.sweep_id = ?1");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, sweep_id);
    struct member *m = NULL;
    int rc, n = 0, cap = 0;
    while ((rc = step(st)) == SQLITE_ROW) {
        if (n == cap) {
            struct member *b = realloc(m, (size_t)(cap = 2 * cap + 16) * sizeof *m);
            if (!b)
                break;
            m = b;
        }
        m[n].id = sqlite3_column_int64(st, 0);
        snprintf(m[n].key, sizeof m[n].key, "%s", sqlite3_column_text(st, 1));
        m[n].state = demqd_state_parse((const char *)sqlite3_column_text(st, 2));
        m[n++].n_other_sweeps = sqlite3_column_int(st, 3);
    }
    rc = rc == SQLITE_DONE ? 0 : rc == SQLITE_ROW ? -ENOMEM : db_fail(d, "sweep jobs");
    done(d, st);
    *out = m;
    *n_out = n;
    return rc;
}

static int unlink_member(struct demqd *d, long long sweep_id, long long job_id)
{
    sqlite3_stmt *st = prep(d, "DELETE FROM sweep_jobs WHERE sweep_id = ? AND job_id = ?");
    if (st) {
        sqlite3_bind_int64(st, 1, sweep_id);
        sqlite3_bind_int64(st, 2, job_id);
    }
    return run(d, st);
}

static int sweep_id_of(struct demqd *d, const char *name, long long *id)
{
    sqlite3_stmt *st = prep(d, "SELECT id FROM sweeps WHERE name = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
    int rc = step(st);
    if (rc == SQLITE_ROW)
        *id = sqlite3_column_int64(st, 0);
    else if (rc == SQLITE_DONE)
        snprintf(d->errmsg, sizeof d->errmsg, "no sweep '%s'", name);
    else
        db_fail(d, "sweep");
    done(d, st);
    return rc == SQLITE_ROW ? 0 : rc == SQLITE_DONE ? -ENOENT : -EIO;
}

int demqd_db_remove_sweep(struct demqd *d, const char *name, json_t *removed, int *n_unlinked,
                          int *n_skipped)
{
    long long sweep_id = 0;
    struct member *m = NULL;
    int n = 0, rc = sweep_id_of(d, name, &sweep_id);
    if (!rc)
        rc = sweep_members(d, sweep_id, &m, &n);
    *n_unlinked = *n_skipped = 0;
    for (int i = 0; !rc && i < n; i++) {
        if (m[i].state < 0 || !is_finished((enum demqd_state)m[i].state)) {
            ++*n_skipped;
        } else if (m[i].n_other_sweeps) {
            rc = unlink_member(d, sweep_id, m[i].id);
            ++*n_unlinked;
        } else if (!(rc = delete_job_row(d, m[i].id))) {
            json_array_append_new(removed, json_string(m[i].key));
        }
    }
    free(m);
    return rc ? rc : drop_empty_sweeps(d);
}

/* The transitions asked for through the API (the diagram at the top). A running job is only
 * marked: its worker is asked to stop, and its end lands in the state asked for. */
static int action(struct demqd *d, const char *key, enum demqd_action a, long long priority,
                  int *is_running)
{
    long long id = 0;
    enum demqd_state state;
    char stop[16];
    int rc = job_state(d, key, &id, &state, stop);
    if (rc)
        return rc;
    const int is_waiting = state == DEMQD_QUEUED || state == DEMQD_HELD;
    *is_running = 0;
    switch (a) {
    case DEMQD_PRIORITY:
        return set_priority(d, id, priority);
    case DEMQD_CANCEL:
    case DEMQD_HOLD:
        if (state == DEMQD_RUNNING) {
            *is_running = 1;
            return set_state(d, id, DEMQD_RUNNING, a == DEMQD_CANCEL ? "cancel" : "hold");
        }
        if (is_waiting)
            return set_state(d, id, a == DEMQD_CANCEL ? DEMQD_CANCELLED : DEMQD_HELD, NULL);
        return conflict(d, a == DEMQD_CANCEL ? "cancel" : "hold", key, state);
    case DEMQD_RELEASE:
        if (state == DEMQD_RUNNING && !strcmp(stop, "hold"))
            return set_state(d, id, DEMQD_RUNNING, NULL); /* the worker returns to queued */
        if (is_waiting)
            return set_state(d, id, DEMQD_QUEUED, NULL);
        return conflict(d, "release", key, state);
    case DEMQD_RETRY:
        if (state != DEMQD_FAILED && state != DEMQD_CANCELLED)
            return conflict(d, "retry", key, state);
        return requeue_failed(d, id);
    }
    return -EINVAL;
}

int demqd_db_action(struct demqd *d, const char *key, enum demqd_action a, long long priority,
                    int *is_running)
{
    int rc = demqd_db_begin(d);
    if (!rc)
        rc = action(d, key, a, priority, is_running);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc)
        demqd_db_rollback(d);
    return rc;
}

/* The parameters of a claimed job, as submitted (validated then): what its worker is given. */
static int row_params(sqlite3_stmt *st, struct demq_job_params *p)
{
    demq_job_params_init(p);
    p->mu = sqlite3_column_double(st, 3);
    p->gamma = sqlite3_column_double(st, 4);
    p->seed = (uint64_t)sqlite3_column_int64(st, 5);
    p->n = (uint64_t)sqlite3_column_int64(st, 6);
    p->pressure = sqlite3_column_double(st, 7);
    p->inertial_number = sqlite3_column_double(st, 8);
    if (sqlite3_column_type(st, 9) != SQLITE_NULL)
        p->cycles = (uint64_t)sqlite3_column_int64(st, 9);
    else
        p->strain = sqlite3_column_double(st, 10);
    if (sqlite3_column_type(st, 11) != SQLITE_NULL &&
        !(p->hires_text = strdup((const char *)sqlite3_column_text(st, 11))))
        return -ENOMEM;
    if (sqlite3_column_type(st, 12) != SQLITE_NULL &&
        !(p->packing = strdup((const char *)sqlite3_column_text(st, 12))))
        return -ENOMEM;
    return 0;
}

void demqd_claim_release(struct demqd_claim *c)
{
    demq_job_params_release(&c->p);
}

/* The attempt's row, with its executor and (Slurm) its job name, in the claim's transaction:
 * the name is in the database before sbatch runs (schema/slurm.md). */
static int insert_attempt(struct demqd *d, struct demqd_claim *c, double now)
{
    c->job_name[0] = 0;
    if (c->name_prefix && snprintf(c->job_name, sizeof c->job_name, "%s%s-%d", c->name_prefix,
                                   c->key, c->attempt_n) >= (int)sizeof c->job_name) {
        snprintf(d->errmsg, sizeof d->errmsg, "claim: the job name is too long");
        return -ENAMETOOLONG;
    }
    sqlite3_stmt *st = prep(d, "INSERT INTO attempts (job_id, n, started_at, host, executor, "
                               "slurm_job_name) VALUES (?, ?, ?, ?, ?, ?)");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, c->job_id);
    sqlite3_bind_int(st, 2, c->attempt_n);
    sqlite3_bind_double(st, 3, now);
    sqlite3_bind_text(st, 4, d->host, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 5, c->executor, -1, SQLITE_STATIC);
    bind_text_or_null(st, 6, c->job_name);
    int rc = run(d, st);
    if (!rc)
        c->attempt_id = sqlite3_last_insert_rowid(d->db);
    return rc;
}

static int claim(struct demqd *d, struct demqd_claim *c)
{
    sqlite3_stmt *st = prep(d, "SELECT id, key, engine_version, mu, gamma, seed, n, pressure, "
                               "inertial_number, cycles, strain, hires_cycles, packing, attempts "
                               "FROM jobs WHERE state = 'queued' AND next_eligible <= ? ORDER BY "
                               "priority DESC, id LIMIT 1");
    if (!st)
        return -EIO;
    sqlite3_bind_double(st, 1, demqd_now());
    int rc = step(st);
    if (rc == SQLITE_ROW) {
        c->job_id = sqlite3_column_int64(st, 0);
        snprintf(c->key, sizeof c->key, "%s", sqlite3_column_text(st, 1));
        c->attempt_n = sqlite3_column_int(st, 13) + 1;
        rc = row_params(st, &c->p);
        if (rc)
            snprintf(d->errmsg, sizeof d->errmsg, "claim: out of memory");
    } else {
        rc = rc == SQLITE_DONE ? -ENOENT : db_fail(d, "claim");
    }
    done(d, st);
    if (rc)
        return rc;
    double now = demqd_now();
    st = prep(d, "UPDATE jobs SET state = 'running', attempts = ?, executor = ?, updated_at = ? "
                 "WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int(st, 1, c->attempt_n);
    sqlite3_bind_text(st, 2, c->executor, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 3, now);
    sqlite3_bind_int64(st, 4, c->job_id);
    if ((rc = run(d, st)))
        return rc;
    return insert_attempt(d, c, now);
}

/* The next eligible queued job becomes running with a new attempt row; -ENOENT if none. On
 * success the caller owns c->p (demqd_claim_release). */
int demqd_db_claim(struct demqd *d, struct demqd_claim *c)
{
    demq_job_params_init(&c->p);
    int rc = demqd_db_begin(d);
    if (!rc)
        rc = claim(d, c);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc) {
        demqd_db_rollback(d);
        demqd_claim_release(c);
    }
    return rc;
}

/* binds a resume point's step and jam step (NULL: not from there) at i and i + 1 */
static void bind_resume(sqlite3_stmt *st, int i, struct demqd_resume from)
{
    const long long v[2] = {from.step, from.jam_step};
    for (int k = 0; k < 2; k++)
        if (v[k] >= 0)
            sqlite3_bind_int64(st, i + k, v[k]);
        else
            sqlite3_bind_null(st, i + k);
}

int demqd_db_attempt_started(struct demqd *d, long long attempt_id, long long pid,
                             struct demqd_resume from)
{
    sqlite3_stmt *st = prep(d, "UPDATE attempts SET pid = ?, resumed_from_step = ?, "
                               "resumed_from_jam_step = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, pid);
    bind_resume(st, 2, from);
    sqlite3_bind_int64(st, 4, attempt_id);
    return run(d, st);
}

int demqd_db_progress(struct demqd *d, long long job_id, const char *json_line)
{
    sqlite3_stmt *st = prep(d, "UPDATE jobs SET progress = ?, progress_at = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, json_line, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 2, demqd_now());
    sqlite3_bind_int64(st, 3, job_id);
    return run(d, st);
}

struct ending {
    enum demqd_state state;
    const char *outcome;
    int failures;
    double next_eligible;
    char error[640];
};

/* A crash (any other exit, a signal, no status): failures + 1 and a backoff of 2^(failures-1)
 * times --retry-backoff, failed at --max-attempts; unless we stopped it ourselves. */
static void crashed(struct demqd *d, const char *stop, enum demqd_state stopped, int failures,
                    const struct demqd_end *x, struct ending *e)
{
    e->outcome = x->hint ? x->hint : "crashed";
    if (x->term_signal)
        snprintf(e->error, sizeof e->error, "worker killed by signal %d", x->term_signal);
    else if (x->exit_status >= 0)
        snprintf(e->error, sizeof e->error, "worker exited %d", x->exit_status);
    else
        snprintf(e->error, sizeof e->error, "worker not started: %s", d->errmsg);
    if (stop[0] || d->is_stopping) { /* we killed it: not the job's fault */
        e->state = stopped;
        return;
    }
    e->failures = failures + 1;
    e->state = e->failures >= d->cfg.max_attempts ? DEMQD_FAILED : DEMQD_QUEUED;
    e->next_eligible = demqd_now() + d->cfg.backoff_s * pow(2.0, e->failures - 1);
}

/* The ends that say nothing about the job itself, named by a hint: lost in a daemon crash (or
 * never confirmed by Slurm), refused by sbatch, cancelled by us before it recorded an end. No
 * failure is counted. 1 if the hint was one of them. */
static int not_the_jobs_fault(enum demqd_state stopped, const struct demqd_end *x, struct ending *e)
{
    if (!x->hint || (strcmp(x->hint, "lost") && strcmp(x->hint, "submit-error") &&
                     strcmp(x->hint, "cancelled")))
        return 0;
    e->state = stopped;
    e->outcome = x->hint;
    if (!strcmp(x->hint, "submit-error"))
        e->next_eligible = x->retry_at;
    return 1;
}

/* Where an attempt's end takes the job (the diagram at the top): the contract says what an
 * exit status means (demq_exit_outcome); a stop that was asked for lands where it was asked
 * (succeeded stays succeeded). x->error, if given, replaces the message made here. */
static void decide(struct demqd *d, const char *stop, int failures, int is_saved,
                   const struct demqd_end *x, struct ending *e)
{
    const enum demqd_state stopped = !strcmp(stop, "cancel") ? DEMQD_CANCELLED
                                     : !strcmp(stop, "hold") ? DEMQD_HELD
                                                             : DEMQD_QUEUED;
    e->failures = failures;
    e->next_eligible = 0;
    e->error[0] = 0;
    const enum demq_outcome o = x->exit_status < 0
                                    ? DEMQ_OUTCOME_CRASHED
                                    : demq_exit_outcome(x->exit_status, x->term_signal);
    if (o == DEMQ_OUTCOME_SUCCEEDED) {
        e->state = DEMQD_SUCCEEDED;
        e->outcome = "succeeded";
    } else if (o == DEMQ_OUTCOME_CHECKPOINTED && !is_saved) {
        /* exit 75 with nothing written (a signal before the job was opened): no failure, but
         * not "checkpointed"; unasked, after a backoff (an engine that did it every time
         * would otherwise be restarted at once, forever) */
        e->state = stopped;
        e->outcome = "stopped";
        if (!stop[0] && !d->is_stopping)
            e->next_eligible = demqd_now() + (d->cfg.backoff_s > 1 ? d->cfg.backoff_s : 1);
        snprintf(e->error, sizeof e->error,
                 "engine exited %d (%s) but wrote no checkpoint: the next attempt starts where "
                 "this one did",
                 x->exit_status, demq_exit_reason(x->exit_status));
    } else if (o == DEMQ_OUTCOME_CHECKPOINTED) {
        e->state = stopped;
        e->outcome = "checkpointed";
    } else if (o == DEMQ_OUTCOME_REFUSED) {
        e->state = stop[0] ? stopped : DEMQD_FAILED;
        e->outcome = "failed";
        snprintf(e->error, sizeof e->error, "engine exited %d (%s): see the attempt's log",
                 x->exit_status, demq_exit_reason(x->exit_status));
    } else if (o == DEMQ_OUTCOME_LOCKED) { /* another engine runs it: ask again later */
        e->state = stopped;
        e->outcome = "locked";
        e->next_eligible = demqd_now() + (d->cfg.backoff_s > 1 ? d->cfg.backoff_s : 1);
        snprintf(e->error, sizeof e->error, "engine exited %d (%s): see the attempt's log",
                 x->exit_status, demq_exit_reason(x->exit_status));
    } else if (!not_the_jobs_fault(stopped, x, e)) {
        crashed(d, stop, stopped, failures, x, e);
    }
    if (x->error && x->error[0])
        snprintf(e->error, sizeof e->error, "%s", x->error);
}

static int update_attempt(struct demqd *d, long long attempt_id, const struct demqd_end *x,
                          const char *outcome)
{
    sqlite3_stmt *st = prep(d, "UPDATE attempts SET ended_at = ?, exit_status = ?, term_signal "
                               "= ?, outcome = ? WHERE id = ? AND ended_at IS NULL");
    if (!st)
        return -EIO;
    sqlite3_bind_double(st, 1, demqd_now());
    if (x->exit_status >= 0 && !x->term_signal)
        sqlite3_bind_int(st, 2, x->exit_status);
    else
        sqlite3_bind_null(st, 2);
    if (x->term_signal)
        sqlite3_bind_int(st, 3, x->term_signal);
    else
        sqlite3_bind_null(st, 3);
    sqlite3_bind_text(st, 4, outcome, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 5, attempt_id);
    return run(d, st);
}

static int update_job(struct demqd *d, long long job_id, const struct ending *e)
{
    sqlite3_stmt *st =
        prep(d, "UPDATE jobs SET state = ?, stop_requested = NULL, failures = ?, next_eligible "
                "= ?, last_error = coalesce(?, last_error), updated_at = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, demqd_state_name[e->state], -1, SQLITE_STATIC);
    sqlite3_bind_int(st, 2, e->failures);
    sqlite3_bind_double(st, 3, e->next_eligible);
    bind_text_or_null(st, 4, e->error);
    sqlite3_bind_double(st, 5, demqd_now());
    sqlite3_bind_int64(st, 6, job_id);
    return run(d, st);
}

/* 1 if the resume point now differs from the attempt's start and is something (a checkpoint
 * was written), or is not known; 0 if the attempt left it as it found it */
static int is_saved(struct demqd *d, long long attempt_id, const struct demqd_resume *now)
{
    if (!now)
        return 1;
    if (now->step < 0 && now->jam_step < 0)
        return 0;
    sqlite3_stmt *st = prep(d, "SELECT coalesce(resumed_from_step, -1), "
                               "coalesce(resumed_from_jam_step, -1) FROM attempts WHERE id = ?");
    if (!st)
        return 1;
    sqlite3_bind_int64(st, 1, attempt_id);
    int saved = 1;
    if (step(st) == SQLITE_ROW)
        saved = sqlite3_column_int64(st, 0) != now->step ||
                sqlite3_column_int64(st, 1) != now->jam_step;
    done(d, st);
    return saved;
}

int demqd_db_end_in(struct demqd *d, long long job_id, long long attempt_id,
                    const struct demqd_end *x)
{
    sqlite3_stmt *st = prep(d, "SELECT coalesce(stop_requested, ''), failures FROM jobs WHERE "
                               "id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, job_id);
    char stop[16] = "";
    int failures = 0, rc = step(st);
    if (rc == SQLITE_ROW) {
        snprintf(stop, sizeof stop, "%s", sqlite3_column_text(st, 0));
        failures = sqlite3_column_int(st, 1);
    }
    rc = rc == SQLITE_ROW ? 0 : db_fail(d, "finish");
    done(d, st);
    if (rc)
        return rc;
    struct ending e;
    decide(d, stop, failures, is_saved(d, attempt_id, x->now), x, &e);
    rc = update_attempt(d, attempt_id, x, e.outcome);
    return rc ? rc : update_job(d, job_id, &e);
}

int demqd_db_end(struct demqd *d, long long job_id, long long attempt_id, const struct demqd_end *x)
{
    int rc = demqd_db_begin(d);
    if (!rc)
        rc = demqd_db_end_in(d, job_id, attempt_id, x);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc)
        demqd_db_rollback(d);
    return rc;
}

/* exit_status -1: no exit status (not started, or lost); hint names such outcomes. */
int demqd_db_finish(struct demqd *d, long long job_id, long long attempt_id, int exit_status,
                    int term_signal, const char *hint, const struct demqd_resume *now)
{
    const struct demqd_end x = {
        .exit_status = exit_status, .term_signal = term_signal, .hint = hint, .now = now};
    return demqd_db_end(d, job_id, attempt_id, &x);
}

/* The earliest next_eligible of the queued jobs that have been in backoff (it may already be
 * past: a job whose backoff ended between the claim and this query); 0 if there is none. */
double demqd_db_next_eligible(struct demqd *d)
{
    sqlite3_stmt *st = prep(d, "SELECT min(next_eligible) FROM jobs WHERE state = 'queued' AND "
                               "next_eligible > 0");
    if (!st)
        return 0;
    double t = step(st) == SQLITE_ROW ? sqlite3_column_double(st, 0) : 0;
    done(d, st);
    return t;
}

struct open_attempt {
    long long job_id, attempt_id, pid;
    char key[DEMQ_KEY_LEN + 1], host[256];
};

/* The rows are read first, then each job is finished in its own transaction. */
int demqd_db_recover(struct demqd *d,
                     void (*stop_old)(struct demqd *d, long long pid, const char *host,
                                      const char *key, int phase))
{
    sqlite3_stmt *st = prep(d, "SELECT j.id, j.key, a.id, a.pid, a.host FROM jobs j LEFT JOIN "
                               "attempts a ON a.job_id = j.id AND a.ended_at IS NULL WHERE "
                               "j.state = 'running' AND coalesce(a.executor, 'local') = "
                               "'local' ORDER BY j.id");
    if (!st)
        return -EIO;
    struct open_attempt *a = NULL;
    int rc, n = 0, cap = 0;
    while ((rc = step(st)) == SQLITE_ROW) {
        if (n == cap) {
            struct open_attempt *b = realloc(a, (size_t)(cap = 2 * cap + 8) * sizeof *a);
            if (!b)
                break;
            a = b;
        }
        struct open_attempt *o = &a[n++];
        o->job_id = sqlite3_column_int64(st, 0);
        snprintf(o->key, sizeof o->key, "%s", sqlite3_column_text(st, 1));
        o->attempt_id = sqlite3_column_int64(st, 2);
        o->pid = sqlite3_column_type(st, 3) == SQLITE_NULL ? 0 : sqlite3_column_int64(st, 3);
        snprintf(o->host, sizeof o->host, "%s",
                 sqlite3_column_text(st, 4) ? (const char *)sqlite3_column_text(st, 4) : "");
    }
    rc = rc == SQLITE_DONE ? 0 : rc == SQLITE_ROW ? -ENOMEM : db_fail(d, "recover");
    done(d, st);
    for (int phase = 0; !rc && phase < 2; phase++)
        for (int i = 0; i < n; i++)
            if (a[i].pid > 0)
                stop_old(d, a[i].pid, a[i].host, a[i].key, phase);
    for (int i = 0; !rc && i < n; i++) {
        rc = demqd_db_finish(d, a[i].job_id, a[i].attempt_id, -1, 0, "lost", NULL);
        if (!rc)
            demqd_log(d, "recovery: job %s was running under a previous daemon: requeued",
                      a[i].key);
    }
    free(a);
    return rc ? rc : n;
}

/* ---- what executors other than the local one keep per attempt ---------------------------- */

int demqd_db_open_attempts(struct demqd *d, const char *executor,
                           void (*each)(void *arg, const struct demqd_open_attempt *a), void *arg)
{
    sqlite3_stmt *st = prep(d, "SELECT j.id, j.key, a.id, a.n, coalesce(a.slurm_job_name, ''), "
                               "coalesce(a.slurm_job_id, 0), coalesce(a.slurm_state, ''), "
                               "coalesce(j.stop_requested, '') FROM attempts a JOIN jobs j ON "
                               "j.id = a.job_id WHERE a.ended_at IS NULL AND a.executor = ? "
                               "ORDER BY a.id");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, executor, -1, SQLITE_STATIC);
    int rc, n = 0;
    while ((rc = step(st)) == SQLITE_ROW) {
        struct demqd_open_attempt a = {.job_id = sqlite3_column_int64(st, 0),
                                       .attempt_id = sqlite3_column_int64(st, 2),
                                       .attempt_n = sqlite3_column_int(st, 3),
                                       .slurm_job_id = sqlite3_column_int64(st, 5)};
        snprintf(a.key, sizeof a.key, "%s", sqlite3_column_text(st, 1));
        snprintf(a.job_name, sizeof a.job_name, "%s", sqlite3_column_text(st, 4));
        snprintf(a.slurm_state, sizeof a.slurm_state, "%s", sqlite3_column_text(st, 6));
        snprintf(a.stop, sizeof a.stop, "%s", sqlite3_column_text(st, 7));
        each(arg, &a);
        n++;
    }
    rc = rc == SQLITE_DONE ? n : db_fail(d, "open attempts");
    done(d, st);
    return rc;
}

int demqd_db_slurm_submitted(struct demqd *d, long long attempt_id, long long slurm_job_id,
                             struct demqd_resume from)
{
    sqlite3_stmt *st = prep(d, "UPDATE attempts SET slurm_job_id = ?, slurm_state = "
                               "coalesce(slurm_state, 'SUBMITTED'), resumed_from_step = ?, "
                               "resumed_from_jam_step = ? WHERE id = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_int64(st, 1, slurm_job_id);
    bind_resume(st, 2, from);
    sqlite3_bind_int64(st, 4, attempt_id);
    return run(d, st);
}

/* Inside the caller's transaction (one per poll). */
int demqd_db_slurm_seen(struct demqd *d, long long attempt_id, const struct demqd_slurm_seen *s)
{
    sqlite3_stmt *st = prep(d, "UPDATE attempts SET slurm_job_id = coalesce(?, slurm_job_id), "
                               "slurm_state = ?, slurm_reason = ?, slurm_node = coalesce(?, "
                               "slurm_node), slurm_restarts = ? WHERE id = ?");
    if (!st)
        return -EIO;
    if (s->slurm_job_id > 0)
        sqlite3_bind_int64(st, 1, s->slurm_job_id);
    else
        sqlite3_bind_null(st, 1);
    bind_text_or_null(st, 2, s->state);
    bind_text_or_null(st, 3, s->reason);
    bind_text_or_null(st, 4, s->node);
    if (s->restarts >= 0)
        sqlite3_bind_int(st, 5, s->restarts);
    else
        sqlite3_bind_null(st, 5);
    sqlite3_bind_int64(st, 6, attempt_id);
    return run(d, st);
}

/* ---- settings: what a state directory keeps across daemons -------------------------------- */

int demqd_db_setting(struct demqd *d, const char *name, char *value, size_t n_value)
{
    sqlite3_stmt *st = prep(d, "SELECT value FROM settings WHERE name = ?");
    if (!st)
        return -EIO;
    sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
    int rc = step(st);
    if (rc == SQLITE_ROW)
        rc = snprintf(value, n_value, "%s", sqlite3_column_text(st, 0)) < (int)n_value
                 ? 0
                 : -ENAMETOOLONG;
    else
        rc = rc == SQLITE_DONE ? -ENOENT : db_fail(d, "setting");
    done(d, st);
    return rc;
}

int demqd_db_set_setting(struct demqd *d, const char *name, const char *value)
{
    int rc = demqd_db_begin(d);
    sqlite3_stmt *st = rc ? NULL
                          : prep(d, "INSERT OR REPLACE INTO settings (name, value) "
                                    "VALUES (?, ?)");
    if (st) {
        sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, value, -1, SQLITE_STATIC);
        rc = run(d, st);
    } else if (!rc) {
        rc = -EIO;
    }
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc)
        demqd_db_rollback(d);
    return rc;
}

/* 1 if the queue has any job (a state directory that was used), 0 if none, or -errno */
int demqd_db_has_jobs(struct demqd *d)
{
    sqlite3_stmt *st = prep(d, "SELECT EXISTS (SELECT 1 FROM jobs)");
    if (!st)
        return -EIO;
    int rc = step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : db_fail(d, "jobs");
    done(d, st);
    return rc;
}
