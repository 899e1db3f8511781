/* api.c - the routes of the HTTP API (schema/api.md): request validation, the calls into the
 * queue and the executor, JSON responses. It never sees sockets or bytes of HTTP. Every error
 * is {"error": "..."} with a 4xx or 5xx status. */
#include <ctype.h>
#include <errno.h>
#include <http_parser.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "demqd.h"

#define SWEEP_MAX_JOBS 100000
#define LIST_MAX 1000

struct reply {
    int status;
    json_t *body;
};

static int reply_json(char **out, int status, json_t *body)
{
    *out = body ? json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    json_decref(body);
    if (!*out) {
        *out = strdup("{\"error\":\"out of memory\"}");
        return 500;
    }
    return status;
}

static int reply_error(char **out, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int reply_error(char **out, int status, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return reply_json(out, status, json_pack("{s:s}", "error", msg));
}

static int db_error(struct demqd *d, char **out, int rc)
{
    if (rc == -ENOENT)
        return reply_error(out, 404, "%s", d->errmsg);
    if (rc == -EBUSY)
        return reply_error(out, 409, "%s", d->errmsg);
    demqd_log(d, "%s", d->errmsg);
    return reply_error(out, 500, "%s", d->errmsg);
}

static json_t *parse_body(const char *body, size_t n, char *err, size_t n_err)
{
    json_error_t e;
    json_t *j = json_loadb(body, n, JSON_REJECT_DUPLICATES, &e);
    if (!j)
        snprintf(err, n_err, "malformed JSON: %s (line %d, column %d)", e.text, e.line, e.column);
    else if (!json_is_object(j)) {
        snprintf(err, n_err, "the request body must be a JSON object");
        json_decref(j);
        j = NULL;
    }
    return j;
}

/* priority and sweep, the fields of a submission that are not job parameters */
static int extra_field(const char *name, json_t *v, long long *priority, const char **sweep,
                       char *err, size_t n_err)
{
    if (!strcmp(name, "priority")) {
        if (!json_is_integer(v) || llabs(json_integer_value(v)) > 1000000000) {
            snprintf(err, n_err, "'priority' must be an integer in [-1e9, 1e9]");
            return -EINVAL;
        }
        *priority = json_integer_value(v);
        return 0;
    }
    if (sweep && !strcmp(name, "sweep")) {
        if (!json_is_string(v) || !demq_is_valid_name(json_string_value(v))) {
            snprintf(err, n_err, "'sweep' must be 1 to 100 characters of [A-Za-z0-9._-]");
            return -EINVAL;
        }
        *sweep = json_string_value(v);
        return 0;
    }
    return -ENOENT;
}

/* A job parameter (API fields of the contract only), or priority and sweep. Workers run in
 * the job directory, so a packing must be named by an absolute path. */
static int field(struct demq_job_params *p, const char *name, json_t *v, long long *priority,
                 const char **sweep, char *err, size_t n_err)
{
    const struct demq_param *def = demq_param_by_name(name);
    int rc = -ENOENT;
    if (def && (def->flags & DEMQ_PARAM_API))
        rc = demq_job_params_set_json(p, def, name, v, err, n_err);
    else
        rc = extra_field(name, v, priority, sweep, err, n_err);
    if (!rc && def == &demq_param_table[DEMQ_P_PACKING] && p->packing[0] != '/') {
        snprintf(err, n_err, "'packing' must be an absolute path");
        rc = -EINVAL;
    }
    if (rc == -ENOENT) {
        snprintf(err, n_err, "unknown field '%s'", name);
        rc = -EINVAL;
    }
    return rc;
}

/* A packing is read by the workers, on this machine: a path that is not a readable regular
 * file now is refused at submission, with the reason, rather than failing every attempt. */
static int check_packing(const struct demq_job_params *p, char *err, size_t n_err)
{
    if (!p->packing)
        return 0;
    struct stat st;
    if (stat(p->packing, &st) != 0 || access(p->packing, R_OK) != 0) {
        snprintf(err, n_err, "packing '%.400s': %s", p->packing, strerror(errno));
        return -EINVAL;
    }
    if (!S_ISREG(st.st_mode)) {
        snprintf(err, n_err, "packing '%.400s' is not a regular file", p->packing);
        return -EINVAL;
    }
    return 0;
}

static int submit_job(struct demqd *d, json_t *req, char **out, const struct demqd_later *later)
{
    (void)later;
    struct demq_job_params p;
    demq_job_params_init(&p);
    long long priority = 0;
    const char *sweep = NULL, *name;
    char err[512], key[DEMQ_KEY_LEN + 1];
    json_t *v;
    json_object_foreach(req, name, v)
    {
        if (field(&p, name, v, &priority, &sweep, err, sizeof err)) {
            demq_job_params_release(&p);
            return reply_error(out, 400, "%s", err);
        }
    }
    if (demq_job_params_check(&p, 0, err, sizeof err) || check_packing(&p, err, sizeof err)) {
        demq_job_params_release(&p);
        return reply_error(out, 400, "%s", err);
    }
    int is_created = 0, rc = demqd_db_begin(d);
    if (!rc)
        rc = demqd_db_submit(d, &p, priority, sweep, key, &is_created);
    demq_job_params_release(&p);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc) {
        demqd_db_rollback(d);
        return db_error(d, out, rc);
    }
    if (is_created)
        demqd_exec_schedule(d);
    json_t *job = demqd_db_job(d, key, 0);
    if (!job) /* committed: say so, a client that submits again finds the same job */
        return reply_error(out, 500, "the job was submitted (key %s) but cannot be read back: %s",
                           key, d->errmsg);
    return reply_json(out, is_created ? 201 : 200,
                      json_pack("{s:b, s:o}", "created", is_created, "job", job));
}

static int grid_axis(struct demqd_grid *g, const char *name, json_t *v, char *err, size_t n_err)
{
    static const char *const axes[] = {"mu", "gamma", "seeds"};
    for (int i = 0; i < 3; i++)
        if (!strcmp(name, axes[i])) {
            if (!json_is_array(v) || json_array_size(v) == 0 || json_array_size(v) > 10000) {
                snprintf(err, n_err, "'%s' must be a list of 1 to 10000 values", name);
                return -EINVAL;
            }
            g->axis[i] = json_incref(v);
            return 0;
        }
    if (!strcmp(name, "name")) {
        if (!json_is_string(v) || !demq_is_valid_name(json_string_value(v))) {
            snprintf(err, n_err,
                     "'name' must be 1 to 100 characters of [A-Za-z0-9._-], not '.' or '..'");
            return -EINVAL;
        }
        snprintf(g->name, sizeof g->name, "%s", json_string_value(v));
        return 0;
    }
    if (!strcmp(name, "mu") || !strcmp(name, "gamma") || !strcmp(name, "seed") ||
        !strcmp(name, "sweep")) {
        snprintf(err, n_err, "unknown field '%s'", name);
        return -EINVAL;
    }
    return field(&g->base, name, v, &g->priority, NULL, err, n_err);
}

/* Every point of the grid is valid before any is inserted: each value of each axis on its own,
 * and the checks across fields (which depend on Gamma only: the cycles a strain gives) once
 * per Gamma. */
static int grid_check(struct demqd_grid *g, char *err, size_t n_err)
{
    static const enum demq_param_id ids[3] = {DEMQ_P_MU, DEMQ_P_GAMMA, DEMQ_P_SEED};
    static const char *const labels[3] = {"mu", "gamma", "seeds"};
    struct demq_job_params p = g->base; /* shares the base's strings: not released */
    for (int a = 0; a < 3; a++)         /* the first point, so that every field is set */
        if (demq_job_params_set_json(&p, &demq_param_table[ids[a]], labels[a],
                                     json_array_get(g->axis[a], 0), err, n_err))
            return -EINVAL;
    for (int a = 0; a < 3; a++)
        for (size_t i = 0; i < json_array_size(g->axis[a]); i++) {
            struct demq_job_params q = p;
            if (demq_job_params_set_json(&q, &demq_param_table[ids[a]], labels[a],
                                         json_array_get(g->axis[a], i), err, n_err) ||
                (a == 1 && demq_job_params_check(&q, 0, err, n_err)))
                return -EINVAL;
        }
    return 0;
}

static int submit_sweep_grid(struct demqd *d, struct demqd_grid *g, json_t *req, char **out,
                             const struct demqd_later *later)
{
    char err[512];
    const char *name;
    json_t *v;
    json_object_foreach(req, name, v)
    {
        if (grid_axis(g, name, v, err, sizeof err))
            return reply_error(out, 400, "%s", err);
    }
    if (!g->name[0] || !g->axis[0] || !g->axis[1] || !g->axis[2])
        return reply_error(out, 400, "a sweep needs 'name', 'mu', 'gamma' and 'seeds'");
    double total = (double)json_array_size(g->axis[0]) * (double)json_array_size(g->axis[1]) *
                   (double)json_array_size(g->axis[2]);
    if (total > SWEEP_MAX_JOBS)
        return reply_error(out, 400, "a sweep of %.0f jobs is more than %d", total, SWEEP_MAX_JOBS);
    if (check_packing(&g->base, err, sizeof err) || grid_check(g, err, sizeof err))
        return reply_error(out, 400, "%s", err);
    int rc = demqd_sweep_start(d, g, later);
    return rc ? reply_error(out, 500, "%s", d->errmsg) : DEMQD_API_LATER;
}

/* POST /v1/sweeps: validated here, inserted by sweep.c in chunks, answered when done. */
static int submit_sweep(struct demqd *d, json_t *req, char **out, const struct demqd_later *later)
{
    struct demqd_grid *g = demqd_grid_create();
    if (!g)
        return reply_error(out, 500, "out of memory");
    int rc = submit_sweep_grid(d, g, req, out, later);
    if (rc != DEMQD_API_LATER)
        demqd_grid_free(g);
    return rc;
}

static int percent_decode(char *s)
{
    char *o = s;
    for (; *s; s++) {
        if (*s == '%') {
            unsigned v;
            if (!s[1] || !s[2] || sscanf(s + 1, "%2x", &v) != 1 || v == 0)
                return -EINVAL;
            *o++ = (char)v;
            s += 2;
        } else {
            *o++ = *s == '+' ? ' ' : *s;
        }
    }
    *o = 0;
    return 0;
}

static int parse_number(const char *s, double *x)
{
    char *end;
    *x = strtod(s, &end);
    return *s && !*end && isfinite(*x) ? 0 : -EINVAL;
}

static int list_param(struct demqd_filter *f, char *k, char *v, char *err, size_t n_err)
{
    double x;
    if (percent_decode(k) || percent_decode(v))
        goto bad;
    if (!strcmp(k, "state")) {
        int s = demqd_state_parse(v);
        if (s < 0)
            goto bad;
        f->state = demqd_state_name[s];
    } else if (!strcmp(k, "sweep")) {
        f->sweep = v;
    } else if (!strcmp(k, "key")) {
        size_t n = strlen(v);
        for (char *c = v; *c; c++)
            *c = (char)tolower((unsigned char)*c);
        if (n < 1 || n > DEMQ_KEY_LEN || strspn(v, "0123456789abcdef") != n)
            goto bad;
        f->key_prefix = v;
    } else if (!strcmp(k, "mu") || !strcmp(k, "gamma")) {
        if (parse_number(v, &x))
            goto bad;
        *(k[0] == 'm' ? &f->mu : &f->gamma) = x;
        *(k[0] == 'm' ? &f->has_mu : &f->has_gamma) = 1;
    } else if (!strcmp(k, "limit") || !strcmp(k, "after")) {
        if (parse_number(v, &x) || x != floor(x) || x < 0 || x > 9e15)
            goto bad;
        if (k[0] == 'l') {
            if (x < 1 || x > LIST_MAX)
                goto bad;
            f->limit = (int)x;
        } else {
            f->after = (long long)x;
        }
    } else {
        snprintf(err, n_err, "unknown query parameter '%s'", k);
        return -EINVAL;
    }
    return 0;
bad:
    snprintf(err, n_err, "bad value for query parameter '%s'", k);
    return -EINVAL;
}

static int list_jobs(struct demqd *d, char *query, char **out)
{
    struct demqd_filter f = {.limit = 100};
    char err[256], *save = NULL;
    for (char *kv = query ? strtok_r(query, "&", &save) : NULL; kv;
         kv = strtok_r(NULL, "&", &save)) {
        char *eq = strchr(kv, '=');
        if (!eq)
            return reply_error(out, 400, "bad query parameter '%s'", kv);
        *eq = 0;
        if (list_param(&f, kv, eq + 1, err, sizeof err))
            return reply_error(out, 400, "%s", err);
    }
    json_t *r = demqd_db_list(d, &f);
    return r ? reply_json(out, 200, r) : db_error(d, out, -EIO);
}

static int status(struct demqd *d, char **out)
{
    return reply_json(out, 200,
                      json_pack("{s:s, s:I, s:s, s:s, s:s, s:s, s:s, s:i, s:i, s:f, s:b, s:i}",
                                "version", DEMQD_VERSION, "pid", (json_int_t)getpid(), "host",
                                d->host, "state_dir", d->cfg.state_dir, "socket",
                                d->cfg.socket_path, "engine", d->cfg.engine, "engine_version",
                                d->engine_version, "workers", d->cfg.workers, "running",
                                d->n_workers, "uptime_s", demqd_now() - d->started_at,
                                "is_stopping", d->is_stopping, "recovered", d->n_recovered));
}

static int job_action(struct demqd *d, const char *key, const char *verb, const char *body,
                      size_t n_body, char **out)
{
    static const char *const verbs[] = {"cancel", "hold", "release", "retry", "priority"};
    int a = -1;
    for (int i = 0; i < 5; i++)
        if (!strcmp(verb, verbs[i]))
            a = i;
    if (a < 0)
        return reply_error(out, 404, "no such action '%s'", verb);
    long long priority = 0;
    char err[512];
    if (a == DEMQD_PRIORITY || n_body) {
        json_t *req = parse_body(body, n_body, err, sizeof err);
        if (!req)
            return reply_error(out, 400, "%s", err);
        const char *name;
        json_t *v;
        int rc = 0, has_priority = 0;
        json_object_foreach(req, name, v)
        {
            if (!rc && a == DEMQD_PRIORITY && !strcmp(name, "priority")) {
                rc = extra_field(name, v, &priority, NULL, err, sizeof err);
                has_priority = 1;
            } else if (!rc) {
                snprintf(err, sizeof err, "unknown field '%s'", name);
                rc = -EINVAL;
            }
        }
        json_decref(req);
        if (!rc && a == DEMQD_PRIORITY && !has_priority) {
            snprintf(err, sizeof err, "'priority' is required");
            rc = -EINVAL;
        }
        if (rc)
            return reply_error(out, 400, "%s", err);
    }
    int is_running = 0, rc = demqd_db_action(d, key, (enum demqd_action)a, priority, &is_running);
    if (rc)
        return db_error(d, out, rc);
    if (is_running && (a == DEMQD_CANCEL || a == DEMQD_HOLD))
        demqd_exec_stop(d, key);
    if (a == DEMQD_RELEASE || a == DEMQD_RETRY || a == DEMQD_PRIORITY)
        demqd_exec_schedule(d);
    json_t *job = demqd_db_job(d, key, 0);
    return job ? reply_json(out, 200, json_pack("{s:o}", "job", job)) : db_error(d, out, -EIO);
}

static int is_key(const char *s)
{
    return strlen(s) == DEMQ_KEY_LEN && strspn(s, "0123456789abcdef") == DEMQ_KEY_LEN;
}

static int with_body(struct demqd *d,
                     int (*fn)(struct demqd *, json_t *, char **, const struct demqd_later *),
                     const char *body, size_t n_body, char **out, const struct demqd_later *later)
{
    char err[512];
    json_t *req = parse_body(body, n_body, err, sizeof err);
    if (!req)
        return reply_error(out, 400, "%s", err);
    int status_code = fn(d, req, out, later);
    json_decref(req);
    return status_code;
}

/* ---- the routes ------------------------------------------------------------------------ */

/* A request as the route table sees it: the path's segments after /v1/. */
struct request {
    char *seg[3];
    int n_seg;
    char *query;
    const char *body;
    size_t n_body;
    const struct demqd_later *later;
};

static int get_status(struct demqd *d, struct request *r, char **out)
{
    (void)r;
    return status(d, out);
}

static int get_summary(struct demqd *d, struct request *r, char **out)
{
    (void)r;
    json_t *s = demqd_db_summary(d);
    return s ? reply_json(out, 200, s) : db_error(d, out, -EIO);
}

static int post_sweeps(struct demqd *d, struct request *r, char **out)
{
    return with_body(d, submit_sweep, r->body, r->n_body, out, r->later);
}

static int post_jobs(struct demqd *d, struct request *r, char **out)
{
    return with_body(d, submit_job, r->body, r->n_body, out, r->later);
}

static int get_jobs(struct demqd *d, struct request *r, char **out)
{
    return list_jobs(d, r->query, out);
}

static int get_job(struct demqd *d, struct request *r, char **out)
{
    json_t *job = demqd_db_job(d, r->seg[1], 1);
    return job ? reply_json(out, 200, json_pack("{s:o}", "job", job))
               : reply_error(out, 404, "%s", d->errmsg);
}

static int post_job_action(struct demqd *d, struct request *r, char **out)
{
    return job_action(d, r->seg[1], r->seg[2], r->body, r->n_body, out);
}

/* ?purge=1 (or true; 0 or false): whether a removal deletes the job directories too */
static int purge_param(char *query, int *is_purge, char *err, size_t n_err)
{
    *is_purge = 0;
    char *save = NULL;
    for (char *kv = query ? strtok_r(query, "&", &save) : NULL; kv;
         kv = strtok_r(NULL, "&", &save)) {
        if (strncmp(kv, "purge=", 6)) {
            snprintf(err, n_err, "unknown query parameter '%.100s'", kv);
            return -EINVAL;
        }
        const char *v = kv + 6;
        if (strcmp(v, "1") && strcmp(v, "true") && strcmp(v, "0") && strcmp(v, "false")) {
            snprintf(err, n_err, "bad value for query parameter 'purge'");
            return -EINVAL;
        }
        *is_purge = !strcmp(v, "1") || !strcmp(v, "true");
    }
    return 0;
}

/* The directories of removed jobs, after the commit (the database never points at a job
 * whose directory is half gone). */
static int purge_dirs(struct demqd *d, json_t *keys, char *err, size_t n_err)
{
    size_t i;
    json_t *k;
    json_array_foreach(keys, i, k)
    {
        if (demqd_exec_purge(d, json_string_value(k))) {
            snprintf(err, n_err, "removed, but %.400s", d->errmsg);
            demqd_log(d, "%s", err);
            return -EIO;
        }
    }
    return 0;
}

static int delete_job(struct demqd *d, struct request *r, char **out)
{
    char err[512];
    int is_purge;
    if (purge_param(r->query, &is_purge, err, sizeof err))
        return reply_error(out, 400, "%s", err);
    const char *key = r->seg[1];
    json_t *job = demqd_db_job(d, key, 0);
    if (!job)
        return reply_error(out, 404, "%s", d->errmsg);
    int rc = demqd_db_begin(d);
    if (!rc)
        rc = demqd_db_remove(d, key);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc) {
        demqd_db_rollback(d);
        json_decref(job);
        return db_error(d, out, rc);
    }
    demqd_log(d, "job %s removed%s", key, is_purge ? " with its directory" : "");
    json_t *keys = json_pack("[s]", key);
    rc = is_purge ? purge_dirs(d, keys, err, sizeof err) : 0;
    json_decref(keys);
    if (rc) {
        json_decref(job);
        return reply_error(out, 500, "%s", err);
    }
    return reply_json(out, 200, json_pack("{s:o, s:b}", "removed", job, "purged", is_purge));
}

static int delete_sweep(struct demqd *d, struct request *r, char **out)
{
    char err[512];
    int is_purge, n_unlinked, n_skipped;
    if (purge_param(r->query, &is_purge, err, sizeof err))
        return reply_error(out, 400, "%s", err);
    const char *name = r->seg[1];
    json_t *removed = json_array();
    int rc = demqd_db_begin(d);
    if (!rc)
        rc = demqd_db_remove_sweep(d, name, removed, &n_unlinked, &n_skipped);
    if (!rc)
        rc = demqd_db_commit(d);
    if (rc) {
        demqd_db_rollback(d);
        json_decref(removed);
        return db_error(d, out, rc);
    }
    demqd_log(d, "sweep %s: %zu job(s) removed%s, %d left in other sweeps, %d not finished", name,
              json_array_size(removed), is_purge ? " with their directories" : "", n_unlinked,
              n_skipped);
    if (is_purge && purge_dirs(d, removed, err, sizeof err)) {
        json_decref(removed);
        return reply_error(out, 500, "%s", err);
    }
    return reply_json(out, 200,
                      json_pack("{s:s, s:o, s:i, s:i, s:b}", "sweep", name, "removed", removed,
                                "unlinked", n_unlinked, "skipped", n_skipped, "purged", is_purge));
}

/* Each path under /v1/ with its methods. "KEY" matches a job key, "*" any segment. */
static const struct route {
    const char *method, *path[3];
    int (*fn)(struct demqd *d, struct request *r, char **out);
} routes[] = {
    {"GET", {"status"}, get_status},
    {"GET", {"summary"}, get_summary},
    {"POST", {"sweeps"}, post_sweeps},
    {"GET", {"jobs"}, get_jobs},
    {"POST", {"jobs"}, post_jobs},
    {"GET", {"jobs", "KEY"}, get_job},
    {"DELETE", {"jobs", "KEY"}, delete_job},
    {"DELETE", {"sweeps", "*"}, delete_sweep},
    {"POST", {"jobs", "KEY", "*"}, post_job_action},
};
#define N_ROUTES (sizeof routes / sizeof routes[0])

/* 1 if the route's path is the request's; *bad_key is set when only a key segment differs */
static int path_matches(const struct route *rt, const struct request *r, int *bad_key)
{
    int n = 0;
    while (n < 3 && rt->path[n])
        n++;
    if (n != r->n_seg)
        return 0;
    int is_bad_key = 0;
    for (int i = 0; i < n; i++) {
        if (!strcmp(rt->path[i], "KEY"))
            is_bad_key |= !is_key(r->seg[i]);
        else if (strcmp(rt->path[i], "*") && strcmp(rt->path[i], r->seg[i]))
            return 0;
    }
    *bad_key |= is_bad_key;
    return !is_bad_key;
}

static int route(struct demqd *d, const char *method, struct request *r, char **out)
{
    char allowed[32] = "";
    int bad_key = 0;
    for (size_t i = 0; i < N_ROUTES; i++) {
        if (!path_matches(&routes[i], r, &bad_key))
            continue;
        if (!strcmp(method, routes[i].method))
            return routes[i].fn(d, r, out);
        size_t len = strlen(allowed);
        snprintf(allowed + len, sizeof allowed - len, "%s%s", len ? " or " : "", routes[i].method);
    }
    if (allowed[0])
        return reply_error(out, 405, "use %s", allowed);
    if (bad_key)
        return reply_error(out, 404, "no job '%s' (a key is 16 hex digits)", r->seg[1]);
    return reply_error(out, 404, "no such resource '/v1/%s'", r->seg[0]);
}

/* Splits "/v1/a/b/c" into the request's segments: 0, or -1 if it is not a path under /v1/ with
 * one to three segments. */
static int split_path(char *path, struct request *r)
{
    char *seg[5];
    int n = 0;
    for (char *save = NULL, *s = strtok_r(path, "/", &save); s; s = strtok_r(NULL, "/", &save))
        if (n < 5)
            seg[n++] = s;
        else
            return -1;
    if (n < 2 || n > 4 || strcmp(seg[0], "v1"))
        return -1;
    r->n_seg = n - 1;
    for (int i = 1; i < n; i++)
        r->seg[i - 1] = seg[i];
    return 0;
}

int demqd_api_handle(struct demqd *d, const char *method, const char *url, const char *body,
                     size_t n_body, char **out, const struct demqd_later *later)
{
    struct http_parser_url u;
    http_parser_url_init(&u);
    if (http_parser_parse_url(url, strlen(url), 0, &u) || !(u.field_set & (1 << UF_PATH)))
        return reply_error(out, 400, "bad request URL");
    char path[8200], query[8200];
    snprintf(path, sizeof path, "%.*s", (int)u.field_data[UF_PATH].len,
             url + u.field_data[UF_PATH].off);
    int has_query = u.field_set & (1 << UF_QUERY);
    if (has_query)
        snprintf(query, sizeof query, "%.*s", (int)u.field_data[UF_QUERY].len,
                 url + u.field_data[UF_QUERY].off);
    if (d->is_stopping && strcmp(method, "GET"))
        return reply_error(out, 503, "the daemon is stopping");
    struct request r = {
        .query = has_query ? query : NULL, .body = body, .n_body = n_body, .later = later};
    if (split_path(path, &r))
        return reply_error(out, 404, "no such resource (the API is under /v1/)");
    return route(d, method, &r, out);
}
