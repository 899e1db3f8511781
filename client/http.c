/* http.c - the daemon's HTTP/JSON API (schema/api.md) spoken with libcurl on its Unix socket:
 * one request, one JSON object back. It knows the API's error convention ({"error": ...}) and
 * nothing of what the routes mean. */
#include "demq.h"

#include <stdlib.h>
#include <string.h>

struct buf {
    char *p;
    size_t n;
};

static size_t on_data(char *p, size_t size, size_t n, void *arg)
{
    struct buf *b = arg;
    char *q = realloc(b->p, b->n + size * n + 1);
    if (!q)
        return 0;
    memcpy(q + b->n, p, size * n);
    b->n += size * n;
    q[b->n] = 0;
    b->p = q;
    return size * n;
}

static int curl_ready(struct demq_ctx *ctx)
{
    if (!ctx->curl && !(ctx->curl = curl_easy_init())) {
        fprintf(stderr, "demq: cannot initialise libcurl\n");
        return DEMQ_RC_NO_DAEMON;
    }
    return 0;
}

static CURLcode perform(struct demq_ctx *ctx, const char *method, const char *url, const char *text,
                        struct buf *b)
{
    CURL *c = ctx->curl;
    struct curl_slist *hdr = curl_slist_append(NULL, "Content-Type: application/json");
    curl_easy_reset(c);
    curl_easy_setopt(c, CURLOPT_UNIX_SOCKET_PATH, ctx->socket);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, hdr);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, b);
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT_MS, 5000L);
    curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, 60000L);
    if (!strcmp(method, "POST"))
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, text ? text : "{}");
    CURLcode rc = curl_easy_perform(c);
    curl_slist_free_all(hdr);
    return rc;
}

static void unreachable(const struct demq_ctx *ctx, CURLcode rc)
{
    if (rc == CURLE_COULDNT_CONNECT)
        fprintf(stderr, "demq: no daemon at '%s'; start one with 'demq daemon start'\n",
                ctx->socket);
    else
        fprintf(stderr, "demq: cannot talk to the daemon at '%s': %s\n", ctx->socket,
                curl_easy_strerror(rc));
}

/* a reply: the object on 2xx, else the daemon's message */
static int reply(const char *text, long status, json_t **out, int is_quiet)
{
    json_t *j = text ? json_loads(text, 0, NULL) : NULL;
    if (status >= 200 && status < 300 && json_is_object(j)) {
        *out = j;
        return 0;
    }
    if (!is_quiet) {
        const char *msg = json_string_value(json_object_get(j, "error"));
        if (msg)
            fprintf(stderr, "demq: %s\n", msg);
        else
            fprintf(stderr, "demq: the daemon answered %ld with no JSON reply\n", status);
    }
    json_decref(j);
    return DEMQ_RC_FAILED;
}

int demq_api_ex(struct demq_ctx *ctx, const char *method, const char *path, json_t *body,
                json_t **out, long *http_status, int is_quiet)
{
    *out = NULL;
    if (http_status)
        *http_status = 0;
    if (curl_ready(ctx)) {
        json_decref(body);
        return DEMQ_RC_NO_DAEMON;
    }
    char url[9000];
    snprintf(url, sizeof url, "http://demqd%s", path);
    char *text = body ? json_dumps(body, JSON_COMPACT) : NULL;
    json_decref(body);
    struct buf b = {0};
    CURLcode crc = perform(ctx, method, url, text, &b);
    free(text);
    long status = 0;
    int rc = DEMQ_RC_NO_DAEMON;
    if (crc != CURLE_OK) {
        if (!is_quiet && !ctx->is_quiet_unreachable)
            unreachable(ctx, crc);
    } else {
        curl_easy_getinfo(ctx->curl, CURLINFO_RESPONSE_CODE, &status);
        rc = reply(b.p, status, out, is_quiet);
    }
    if (http_status)
        *http_status = status;
    free(b.p);
    return rc;
}

int demq_api(struct demq_ctx *ctx, const char *method, const char *path, json_t *body, json_t **out)
{
    return demq_api_ex(ctx, method, path, body, out, NULL, 0);
}

void demq_url_add(struct demq_ctx *ctx, char *q, size_t cap, const char *k, const char *v)
{
    if (!v || curl_ready(ctx))
        return;
    size_t n = strlen(q);
    char *e = curl_easy_escape(ctx->curl, v, 0);
    snprintf(q + n, cap - n, "%s%s=%s", n ? "&" : "", k, e ? e : "");
    curl_free(e);
}

int demq_daemon_state_dir(struct demq_ctx *ctx, char *out, size_t cap)
{
    json_t *s;
    int rc = demq_api(ctx, "GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    snprintf(out, cap, "%s", demq_str(s, "state_dir"));
    json_decref(s);
    return 0;
}

void demq_http_cleanup(struct demq_ctx *ctx)
{
    if (ctx->curl)
        curl_easy_cleanup(ctx->curl);
    ctx->curl = NULL;
}
