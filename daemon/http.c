/* http.c - the HTTP/1.1 server on the Unix socket: accepts connections, parses requests with
 * libhttp-parser, enforces the URL and body limits and writes the responses api.c makes. It
 * knows no routes. Requests on one connection are answered in order (each is handled to the end
 * inside on_message_complete: the API never waits), keep-alive as the client asks.
 *
 * A connection owns its uv_pipe_t, an idle timer (restarted by every read; when it fires after
 * --idle-timeout the connection is closed) and its buffers, and is freed when both handles have
 * closed; a pending write holds its own buffer, freed in its callback (also when cancelled by
 * close). */
#include <errno.h>
#include <http_parser.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "demqd.h"

#define URL_MAX_BYTES 8192
#define MAX_CONNS 1024

struct conn {
    struct demqd *d;
    uv_pipe_t h;
    uv_timer_t idle;
    int n_handles_closed;
    http_parser parser;
    char url[URL_MAX_BYTES + 1];
    size_t n_url;
    char *body;
    size_t n_body, cap_body;
    int is_too_large, is_url_too_long, is_closing, has_last_response, is_eof;
    int n_pending_writes;
};

struct write_req {
    uv_write_t req;
    struct conn *c;
    int is_last;
    char *data;
};

static http_parser_settings settings;

static void conn_closed(uv_handle_t *h)
{
    struct conn *c = h->data;
    if (++c->n_handles_closed < 2)
        return;
    c->d->n_conns--;
    free(c->body);
    free(c);
}

static void conn_close(struct conn *c)
{
    if (!c->is_closing) {
        c->is_closing = 1;
        uv_close((uv_handle_t *)&c->idle, conn_closed);
        uv_close((uv_handle_t *)&c->h, conn_closed);
    }
}

static void on_idle(uv_timer_t *t)
{
    conn_close(t->data);
}

static void idle_restart(struct conn *c)
{
    uv_timer_start(&c->idle, on_idle, (uint64_t)(c->d->cfg.idle_timeout_s * 1000.0 + 0.5), 0);
}

static void on_written(uv_write_t *req, int status)
{
    struct write_req *w = (struct write_req *)req;
    w->c->n_pending_writes--;
    if (status || w->is_last || (w->c->is_eof && !w->c->n_pending_writes))
        conn_close(w->c);
    free(w->data);
    free(w);
}

static const char *reason(int status)
{
    switch (status) {
    case 200:
        return "OK";
    case 201:
        return "Created";
    case 400:
        return "Bad Request";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 409:
        return "Conflict";
    case 413:
        return "Payload Too Large";
    case 414:
        return "URI Too Long";
    case 503:
        return "Service Unavailable";
    default:
        return status >= 500 ? "Internal Server Error" : "Error";
    }
}

static void respond(struct conn *c, int status, char *body, int is_last)
{
    if (c->is_closing || c->has_last_response) { /* nothing after a Connection: close */
        free(body);
        return;
    }
    size_t n_body = strlen(body);
    struct write_req *w = calloc(1, sizeof *w);
    char *data = malloc(n_body + 256);
    if (!w || !data) {
        free(w);
        free(data);
        free(body);
        conn_close(c);
        return;
    }
    int n = snprintf(data, 256,
                     "HTTP/1.1 %d %s\r\nContent-Type: application/json\r\nContent-Length: "
                     "%zu\r\n%s\r\n",
                     status, reason(status), n_body + 1, is_last ? "Connection: close\r\n" : "");
    memcpy(data + n, body, n_body);
    data[n + n_body] = '\n';
    free(body);
    w->c = c;
    w->is_last = is_last;
    if (is_last) {
        c->has_last_response = 1;
        uv_read_stop((uv_stream_t *)&c->h);
    }
    w->data = data;
    uv_buf_t buf = uv_buf_init(data, (unsigned)(n + n_body + 1));
    if (uv_write(&w->req, (uv_stream_t *)&c->h, &buf, 1, on_written)) {
        free(data);
        free(w);
        conn_close(c);
        return;
    }
    c->n_pending_writes++;
}

static void respond_error(struct conn *c, int status, const char *msg)
{
    json_t *o = json_pack("{s:s}", "error", msg);
    char *body = o ? json_dumps(o, JSON_COMPACT) : NULL;
    json_decref(o);
    respond(c, status, body ? body : strdup("{}"), 1);
}

static int on_message_begin(http_parser *p)
{
    struct conn *c = p->data;
    c->n_url = 0;
    c->n_body = 0;
    return 0;
}

static int on_url(http_parser *p, const char *at, size_t len)
{
    struct conn *c = p->data;
    if (c->n_url + len > URL_MAX_BYTES) {
        c->is_url_too_long = 1;
        return -1;
    }
    memcpy(c->url + c->n_url, at, len);
    c->n_url += len;
    return 0;
}

static int on_headers_complete(http_parser *p)
{
    struct conn *c = p->data;
    if (p->content_length != ULLONG_MAX && p->content_length > c->d->cfg.body_limit_bytes) {
        c->is_too_large = 1;
        return -1;
    }
    return 0;
}

static int on_body(http_parser *p, const char *at, size_t len)
{
    struct conn *c = p->data;
    if (c->n_body + len > c->d->cfg.body_limit_bytes) {
        c->is_too_large = 1;
        return -1;
    }
    if (c->n_body + len + 1 > c->cap_body) {
        size_t cap = 2 * (c->n_body + len) + 1024;
        char *b = realloc(c->body, cap);
        if (!b)
            return -1;
        c->body = b;
        c->cap_body = cap;
    }
    memcpy(c->body + c->n_body, at, len);
    c->n_body += len;
    return 0;
}

static int on_message_complete(http_parser *p)
{
    struct conn *c = p->data;
    c->url[c->n_url] = 0;
    char *body = NULL;
    int status = demqd_api_handle(c->d, http_method_str(p->method), c->url, c->body ? c->body : "",
                                  c->n_body, &body);
    respond(c, status, body ? body : strdup("{}"), !http_should_keep_alive(p));
    return 0;
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    (void)h;
    buf->base = malloc(suggested);
    buf->len = buf->base ? suggested : 0;
}

static void on_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct conn *c = s->data;
    if (nread < 0) { /* EOF or error: close once the answers are written */
        c->is_eof = 1;
        uv_read_stop(s);
        if (!c->n_pending_writes || nread != UV_EOF)
            conn_close(c);
    } else if (nread > 0 && !c->is_closing) {
        idle_restart(c);
        size_t done = http_parser_execute(&c->parser, &settings, buf->base, (size_t)nread);
        enum http_errno e = HTTP_PARSER_ERRNO(&c->parser);
        if (c->is_too_large) {
            char msg[128];
            snprintf(msg, sizeof msg, "request body larger than %zu bytes",
                     c->d->cfg.body_limit_bytes);
            respond_error(c, 413, msg);
        } else if (c->is_url_too_long) {
            respond_error(c, 414, "request URL too long");
        } else if (e != HPE_OK || done != (size_t)nread) {
            char msg[256];
            snprintf(msg, sizeof msg, "bad HTTP request: %s", http_errno_description(e));
            respond_error(c, 400, msg);
        }
        if (c->is_too_large || c->is_url_too_long || e != HPE_OK)
            uv_read_stop(s);
    }
    free(buf->base);
}

static void on_connection(uv_stream_t *server, int status)
{
    struct demqd *d = server->data;
    if (status < 0)
        return;
    struct conn *c = calloc(1, sizeof *c);
    if (!c)
        return;
    c->d = d;
    uv_pipe_init(d->loop, &c->h, 0);
    c->h.data = c;
    uv_timer_init(d->loop, &c->idle);
    c->idle.data = c;
    d->n_conns++;
    if (uv_accept(server, (uv_stream_t *)&c->h) || d->n_conns > MAX_CONNS || d->is_stopping) {
        conn_close(c);
        return;
    }
    http_parser_init(&c->parser, HTTP_REQUEST);
    c->parser.data = c;
    idle_restart(c);
    uv_read_start((uv_stream_t *)&c->h, on_alloc, on_read);
}

/* The socket is created owner-only (umask around bind) and then chmod'ed, so it is never
 * reachable by others, even for a moment. */
int demqd_http_start(struct demqd *d)
{
    settings.on_message_begin = on_message_begin;
    settings.on_url = on_url;
    settings.on_headers_complete = on_headers_complete;
    settings.on_body = on_body;
    settings.on_message_complete = on_message_complete;
    if (strlen(d->cfg.socket_path) >= 108) {
        snprintf(d->errmsg, sizeof d->errmsg,
                 "socket path '%s' is longer than 107 bytes: use --socket", d->cfg.socket_path);
        return -ENAMETOOLONG;
    }
    uv_pipe_init(d->loop, &d->server, 0);
    d->server.data = d;
    unlink(d->cfg.socket_path); /* we hold the state dir's lock: a socket there is stale */
    mode_t old = umask(0077);
    int rc = uv_pipe_bind(&d->server, d->cfg.socket_path);
    umask(old);
    if (!rc)
        rc = chmod(d->cfg.socket_path, 0600) ? -errno : 0;
    if (!rc)
        rc = uv_listen((uv_stream_t *)&d->server, 128, on_connection);
    if (rc)
        snprintf(d->errmsg, sizeof d->errmsg, "cannot listen on '%s': %s", d->cfg.socket_path,
                 uv_strerror(rc));
    return rc;
}

void demqd_http_stop(struct demqd *d)
{
    if (!uv_is_closing((uv_handle_t *)&d->server))
        uv_close((uv_handle_t *)&d->server, NULL);
    unlink(d->cfg.socket_path);
}
