/* select.c - which jobs a command means: one job by id, key or unique key prefix (as git takes
 * an abbreviated hash), the jobs matching filters (all pages of GET /v1/jobs), and the
 * ids-or-sweep selection of the actions, rm and analyze, with its messages written once. */
#include "demq.h"

#include <string.h>

static int is_key(const char *s)
{
    return strlen(s) == DEMQ_KEY_LEN && strspn(s, "0123456789abcdef") == DEMQ_KEY_LEN;
}

/* the key of job number n, or "" if there is none */
static int key_of_id(struct demq_ctx *ctx, uint64_t n, char key[DEMQ_KEY_LEN + 1])
{
    char path[128];
    json_t *r;
    snprintf(path, sizeof path, "/v1/jobs?limit=1&after=%llu", (unsigned long long)n - 1);
    int rc = demq_api(ctx, "GET", path, NULL, &r);
    if (rc)
        return rc;
    json_t *j = json_array_get(json_object_get(r, "jobs"), 0);
    key[0] = 0;
    if (j && demq_int(j, "id") == (long long)n)
        snprintf(key, DEMQ_KEY_LEN + 1, "%s", demq_str(j, "key"));
    json_decref(r);
    return 0;
}

/* 4 to 15 hex digits that are no id (a decimal number without a leading zero) */
static int is_key_prefix(const char *s)
{
    size_t n = strlen(s);
    int is_decimal = strspn(s, "0123456789") == n && s[0] != '0';
    return n >= 4 && n < DEMQ_KEY_LEN && strspn(s, "0123456789abcdefABCDEF") == n && !is_decimal;
}

static void print_keys(json_t *jobs)
{
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j) fprintf(stderr, "%s%s", i ? ", " : "", demq_str(j, "key"));
}

/* the one key that starts with prefix, as git resolves an abbreviated hash */
static int key_of_prefix(struct demq_ctx *ctx, const char *prefix, char key[DEMQ_KEY_LEN + 1])
{
    char q[64] = "", path[128];
    demq_url_add(ctx, q, sizeof q, "key", prefix);
    snprintf(path, sizeof path, "/v1/jobs?%s&limit=4", q);
    json_t *r;
    int rc = demq_api(ctx, "GET", path, NULL, &r);
    if (rc)
        return rc;
    json_t *jobs = json_object_get(r, "jobs");
    if (json_array_size(jobs) == 1) {
        snprintf(key, DEMQ_KEY_LEN + 1, "%s", demq_str(json_array_get(jobs, 0), "key"));
    } else if (!json_array_size(jobs)) {
        fprintf(stderr, "demq: no job with a key starting '%s'; list them with 'demq ls'\n",
                prefix);
        rc = DEMQ_RC_FAILED;
    } else {
        fprintf(stderr, "demq: the key prefix '%s' is ambiguous: ", prefix);
        print_keys(jobs);
        fprintf(stderr, "%s; give more digits\n",
                json_is_null(json_object_get(r, "next")) ? "" : ", ...");
        rc = DEMQ_RC_FAILED;
    }
    json_decref(r);
    return rc;
}

int demq_get_job(struct demq_ctx *ctx, const char *id, json_t **job)
{
    char key[DEMQ_KEY_LEN + 1], path[64];
    uint64_t n;
    int rc;
    *job = NULL;
    if (is_key(id)) {
        snprintf(key, sizeof key, "%s", id);
    } else if (is_key_prefix(id)) {
        if ((rc = key_of_prefix(ctx, id, key)))
            return rc;
    } else if (!demq_parse_u64(id, &n) && n > 0 && n <= (uint64_t)LLONG_MAX) {
        if ((rc = key_of_id(ctx, n, key)))
            return rc;
        if (!key[0]) {
            fprintf(stderr, "demq: no job %llu; list them with 'demq ls'\n", (unsigned long long)n);
            return DEMQ_RC_FAILED;
        }
    } else {
        return demq_usage_error(ctx,
                                "'%s' is not a job id (a number) or key (16 hex digits, or "
                                "at least the first 4)",
                                id);
    }
    snprintf(path, sizeof path, "/v1/jobs/%s", key);
    json_t *r;
    rc = demq_api(ctx, "GET", path, NULL, &r);
    if (rc)
        return rc;
    *job = json_incref(json_object_get(r, "job"));
    json_decref(r);
    return 0;
}

/* one page of the list after job `after`: appended to jobs; *after is the next page's, or -1 */
static int list_page(struct demq_ctx *ctx, const char *q, json_t *jobs, long long *after)
{
    char path[4200];
    snprintf(path, sizeof path, "/v1/jobs?%s%slimit=1000&after=%lld", q, *q ? "&" : "", *after);
    json_t *r;
    int rc = demq_api(ctx, "GET", path, NULL, &r);
    if (rc)
        return rc;
    json_array_extend(jobs, json_object_get(r, "jobs"));
    json_t *next = json_object_get(r, "next");
    *after = json_is_integer(next) ? json_integer_value(next) : -1;
    json_decref(r);
    return 0;
}

int demq_list_jobs(struct demq_ctx *ctx, const struct demq_filter *f, json_t **jobs)
{
    char q[4096] = "";
    demq_url_add(ctx, q, sizeof q, "state", f->state);
    demq_url_add(ctx, q, sizeof q, "sweep", f->sweep);
    demq_url_add(ctx, q, sizeof q, "mu", f->mu);
    demq_url_add(ctx, q, sizeof q, "gamma", f->gamma);
    *jobs = json_array();
    long long after = 0;
    while (after >= 0) {
        int rc = list_page(ctx, q, *jobs, &after);
        if (rc) {
            json_decref(*jobs);
            *jobs = NULL;
            return rc;
        }
    }
    return 0;
}

static int select_sweep(struct demq_ctx *ctx, const char *sweep, json_t **jobs)
{
    const struct demq_filter f = {.sweep = sweep};
    int rc = demq_list_jobs(ctx, &f, jobs);
    if (rc)
        return rc;
    if (json_array_size(*jobs))
        return 0;
    fprintf(stderr, "demq: sweep '%s' has no jobs; list sweeps with 'demq ls'\n", sweep);
    json_decref(*jobs);
    *jobs = NULL;
    return DEMQ_RC_FAILED;
}

int demq_select_jobs(struct demq_ctx *ctx, char **ids, int n_ids, const char *sweep,
                     int is_keep_going, json_t **jobs, int *n_missing)
{
    *jobs = NULL;
    if (n_missing)
        *n_missing = 0;
    if (!n_ids && !sweep)
        return demq_usage_error(ctx, "which jobs? give ids or keys, or --sweep NAME");
    if (n_ids && sweep)
        return demq_usage_error(ctx, "give ids or --sweep, not both");
    if (sweep)
        return select_sweep(ctx, sweep, jobs);
    *jobs = json_array();
    for (int i = 0; i < n_ids; i++) {
        json_t *j;
        int rc = demq_get_job(ctx, ids[i], &j);
        if (rc == DEMQ_RC_FAILED && is_keep_going) {
            if (n_missing)
                ++*n_missing;
            continue;
        }
        if (rc) {
            json_decref(*jobs);
            *jobs = NULL;
            return rc;
        }
        json_array_append_new(*jobs, j);
    }
    return 0;
}
