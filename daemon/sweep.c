/* sweep.c - a sweep's points go into the queue in chunks, so that one large sweep (10^5 jobs)
 * does not stall the loop: each turn of the loop inserts points for at most CHUNK_S seconds in
 * one transaction, commits, and lets other requests in. The client's answer (the keys, how many
 * were new) is sent when the last chunk is committed. A sweep is therefore not atomic: if the
 * daemon stops or dies half way, the chunks committed stay, and submitting the same sweep again
 * adds the rest (a point already in the queue is the same job). It validates nothing: api.c
 * does, before. */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "demqd.h"

#define CHUNK_S 0.004 /* of inserting per turn of the loop: the latency other requests see */

struct sweep {
    struct demqd *d;
    struct demqd_grid *g;
    struct demqd_later later;
    uv_idle_t idle;
    size_t n[3], next; /* points, and the next one in i-major order */
    size_t per_chunk;  /* points the last chunk managed in CHUNK_S */
    json_t *keys;
    int n_created, is_answered;
};

struct demqd_grid *demqd_grid_create(void)
{
    struct demqd_grid *g = calloc(1, sizeof *g);
    if (g)
        demq_job_params_init(&g->base);
    return g;
}

void demqd_grid_free(struct demqd_grid *g)
{
    if (!g)
        return;
    for (int i = 0; i < 3; i++)
        json_decref(g->axis[i]);
    demq_job_params_release(&g->base);
    free(g);
}

static size_t n_points(const struct sweep *s)
{
    return s->n[0] * s->n[1] * s->n[2];
}

/* {"error": "WHY: N of M jobs were submitted; ..."} */
static char *error_body(const char *why, size_t done, size_t total)
{
    char msg[768];
    snprintf(msg, sizeof msg,
             "%s: %zu of %zu jobs were submitted; submit the sweep again for "
             "the rest",
             why, done, total);
    json_t *o = json_pack("{s:s}", "error", msg);
    char *body = o ? json_dumps(o, JSON_COMPACT) : NULL;
    json_decref(o);
    return body;
}

static void answer(struct sweep *s, int status, char *body)
{
    if (!s->is_answered) {
        s->is_answered = 1;
        s->later.answer(s->later.ctx, status, body);
    } else {
        free(body);
    }
}

static void sweep_closed(uv_handle_t *h)
{
    struct sweep *s = h->data;
    answer(s, 503, error_body("the daemon is stopping", s->next, n_points(s)));
    json_decref(s->keys);
    demqd_grid_free(s->g);
    free(s);
}

static int insert_point(struct sweep *s, size_t p)
{
    struct demqd_grid *g = s->g;
    size_t k = p % s->n[2], j = (p / s->n[2]) % s->n[1], i = p / (s->n[2] * s->n[1]);
    struct demq_job_params q = g->base; /* shares the base's strings: not released */
    const struct demq_param *t = demq_param_table;
    char err[256], key[DEMQ_KEY_LEN + 1];
    /* validated by api.c: these cannot fail */
    demq_job_params_set_json(&q, &t[DEMQ_P_MU], "mu", json_array_get(g->axis[0], i), err,
                             sizeof err);
    demq_job_params_set_json(&q, &t[DEMQ_P_GAMMA], "gamma", json_array_get(g->axis[1], j), err,
                             sizeof err);
    demq_job_params_set_json(&q, &t[DEMQ_P_SEED], "seed", json_array_get(g->axis[2], k), err,
                             sizeof err);
    int is_created, rc = demqd_db_submit(s->d, &q, g->priority, g->name, key, &is_created);
    if (!rc) {
        s->n_created += is_created;
        rc = json_array_append_new(s->keys, json_string(key)) ? -ENOMEM : 0;
    }
    return rc;
}

/* One chunk: at most CHUNK_S seconds of points in one transaction (db.c says why only the last
 * one waits for the disk). */
static int chunk(struct sweep *s)
{
    const double t_end = demqd_now() + CHUNK_S;
    size_t p = s->next;
    /* the last chunk (what is left fits in one) is committed durably, before the answer */
    const int is_last = n_points(s) - p <= s->per_chunk;
    int rc = demqd_db_begin_batch(s->d, is_last);
    while (!rc && p < n_points(s)) {
        rc = insert_point(s, p++);
        if (!is_last && (p & 15) == 0 && demqd_now() > t_end)
            break;
    }
    if (!rc)
        rc = demqd_db_commit_batch(s->d);
    if (!rc && !is_last && p - s->next > 16)
        s->per_chunk = p - s->next;
    if (rc) {
        demqd_db_rollback(s->d);
        return rc;
    }
    s->next = p;
    return 0;
}

static void on_idle(uv_idle_t *h)
{
    struct sweep *s = h->data;
    struct demqd *d = s->d;
    if (d->is_stopping) {
        uv_close((uv_handle_t *)h, sweep_closed);
        return;
    }
    int rc = chunk(s);
    if (rc) {
        demqd_log(d, "sweep %s: %s", s->g->name, d->errmsg);
        answer(s, 500, error_body(d->errmsg, s->next, n_points(s)));
    } else if (s->next == n_points(s)) {
        if (s->n_created)
            d->ex->schedule(d);
        json_t *o = json_pack("{s:s, s:I, s:i, s:O}", "sweep", s->g->name, "jobs",
                              (json_int_t)json_array_size(s->keys), "created", s->n_created, "keys",
                              s->keys);
        char *body = o ? json_dumps(o, JSON_COMPACT) : NULL;
        json_decref(o);
        answer(s, body ? (s->n_created ? 201 : 200) : 500, body);
    } else {
        return; /* more next turn */
    }
    uv_close((uv_handle_t *)h, sweep_closed);
}

int demqd_sweep_start(struct demqd *d, struct demqd_grid *g, const struct demqd_later *later)
{
    struct sweep *s = calloc(1, sizeof *s);
    json_t *keys = json_array();
    if (!s || !keys) {
        free(s);
        json_decref(keys);
        snprintf(d->errmsg, sizeof d->errmsg, "out of memory");
        return -ENOMEM;
    }
    *s = (struct sweep){.d = d, .g = g, .later = *later, .keys = keys, .per_chunk = 64};
    for (int i = 0; i < 3; i++)
        s->n[i] = json_array_size(g->axis[i]);
    uv_idle_init(d->loop, &s->idle);
    s->idle.data = s;
    uv_idle_start(&s->idle, on_idle);
    return 0;
}
