/* http.c - the HTTP/1.1 server on the Unix socket: accepts connections, parses requests with
 * libhttp-parser, enforces the URL and body limits and writes the responses api.c makes. It
 * knows no routes. Requests on one connection are answered in order (each is handled to the end
 * inside on_message_complete: the API never waits), keep-alive as the client asks.
 *
 * A connection owns its uv_pipe_t, a timer and its buffers, and is freed when both handles have
 * closed and no answer is owed on it any more (n_refs). Between requests the timer is the idle
 * timeout (restarted by every read: --idle-timeout); from a request's first byte to its last it
 * is the request timeout, which reads do not restart (a client that trickles its headers, a
 * slowloris, gets 408 after --request-timeout). A pending write holds its own buffer, freed in
 * its callback (also when cancelled by close). A route that answers later (DEMQD_API_LATER)
 * holds a reference; the parser is paused meanwhile, and bytes of further requests that arrived
 * are kept and parsed after the answer, so answers stay in order. Past MAX_CONNS connections a
 * new one gets 503 and is closed. */
#include <errno.h>
#include <http_parser.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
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
    int is_in_request, is_waiting; /* a request is being read / its answer is owed */
    int n_pending_writes;
    int n_refs; /* answers owed (DEMQD_API_LATER) */
    int should_keep_alive;
    char *stash; /* bytes read while waiting */
    size_t n_stash;
};

struct write_req {
    uv_write_t req;
    struct conn *c;
    int is_last;
    char *data;
};

static http_parser_settings settings;

static void conn_free(struct conn *c)
{
    if (c->n_handles_closed < 2 || c->n_refs)
        return;
    c->d->n_conns--;
    free(c->body);
    free(c->stash);
    free(c);
}

static void conn_closed(uv_handle_t *h)
{
    struct conn *c = h->data;
    c->n_handles_closed++;
    conn_free(c);
}

static void conn_close(struct conn *c)
{
    if (!c->is_closing) {
        c->is_closing = 1;
        uv_close((uv_handle_t *)&c->idle, conn_closed);
        uv_close((uv_handle_t *)&c->h, conn_closed);
    }
}

static void respond_error(struct conn *c, int status, const char *msg);

static void on_idle(uv_timer_t *t)
{
    struct conn *c = t->data;
    if (c->is_in_request && !c->is_waiting) /* a request that never completed */
        respond_error(c, 408, "request not complete within the request timeout");
    else if (!c->is_waiting)
        conn_close(c);
}

static void timer_start(struct conn *c, double s)
{
    uv_timer_start(&c->idle, on_idle, (uint64_t)(s * 1000.0 + 0.5), 0);
}

/* between requests: idle timeout, restarted by every read */
static void idle_restart(struct conn *c)
{
    if (!c->is_in_request && !c->is_waiting)
        timer_start(c, c->d->cfg.idle_timeout_s);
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
    case 408:
        return "Request Timeout";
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
    c->is_in_request = 1;
    timer_start(c, c->d->cfg.request_timeout_s); /* not restarted by reads */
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

static void parse_more(struct conn *c, const char *data, size_t n);
static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf);
static void on_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf);

/* The answer of a DEMQD_API_LATER route: written in its turn, then the requests that arrived
 * meanwhile are parsed. */
static void answer_later(void *ctx, int status, char *body)
{
    struct conn *c = ctx;
    c->is_waiting = 0;
    c->n_refs--;
    respond(c, status, body ? body : strdup("{}"), !c->should_keep_alive);
    if (c->is_closing) {
        conn_free(c);
        return;
    }
    idle_restart(c);
    http_parser_pause(&c->parser, 0);
    char *stash = c->stash;
    size_t n = c->n_stash;
    c->stash = NULL;
    c->n_stash = 0;
    if (n)
        parse_more(c, stash, n);
    free(stash);
    if (!c->is_closing && !c->has_last_response && !c->is_waiting)
        uv_read_start((uv_stream_t *)&c->h, on_alloc, on_read);
}

static int on_message_complete(http_parser *p)
{
    struct conn *c = p->data;
    c->url[c->n_url] = 0;
    c->is_in_request = 0;
    c->should_keep_alive = http_should_keep_alive(p);
    char *body = NULL;
    struct demqd_later later = {answer_later, c};
    int status = demqd_api_handle(c->d, http_method_str(p->method), c->url, c->body ? c->body : "",
                                  c->n_body, &body, &later);
    if (status == DEMQD_API_LATER) {
        c->is_waiting = 1;
        c->n_refs++;
        uv_timer_stop(&c->idle);
        uv_read_stop((uv_stream_t *)&c->h);
        http_parser_pause(p, 1); /* what follows in this buffer waits in the stash */
        return 0;
    }
    respond(c, status, body ? body : strdup("{}"), !c->should_keep_alive);
    idle_restart(c);
    return 0;
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    (void)h;
    buf->base = malloc(suggested);
    buf->len = buf->base ? suggested : 0;
}

static int stash_rest(struct conn *c, const char *data, size_t n)
{
    char *s = realloc(c->stash, c->n_stash + n);
    if (!s)
        return -1;
    memcpy(s + c->n_stash, data, n);
    c->stash = s;
    c->n_stash += n;
    return 0;
}

static void parse_more(struct conn *c, const char *data, size_t n)
{
    size_t done = http_parser_execute(&c->parser, &settings, data, n);
    enum http_errno e = HTTP_PARSER_ERRNO(&c->parser);
    if (e == HPE_PAUSED) { /* an answer is owed: keep the rest for later */
        if (done < n && stash_rest(c, data + done, n - done))
            conn_close(c);
        return;
    }
    if (c->is_too_large) {
        char msg[128];
        snprintf(msg, sizeof msg, "request body larger than %zu bytes", c->d->cfg.body_limit_bytes);
        respond_error(c, 413, msg);
    } else if (c->is_url_too_long) {
        respond_error(c, 414, "request URL too long");
    } else if (e != HPE_OK || done != n) {
        char msg[256];
        snprintf(msg, sizeof msg, "bad HTTP request: %s", http_errno_description(e));
        respond_error(c, 400, msg);
    }
    if (c->is_too_large || c->is_url_too_long || e != HPE_OK)
        uv_read_stop((uv_stream_t *)&c->h);
}

static void on_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct conn *c = s->data;
    if (nread < 0) { /* EOF or error: close once the answers are written */
        c->is_eof = 1;
        uv_read_stop(s);
        if ((!c->n_pending_writes && !c->is_waiting) || nread != UV_EOF)
            conn_close(c);
    } else if (nread > 0 && !c->is_closing) {
        idle_restart(c);
        if (c->is_waiting) {
            if (stash_rest(c, buf->base, (size_t)nread))
                conn_close(c);
        } else {
            parse_more(c, buf->base, (size_t)nread);
        }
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
    if (uv_accept(server, (uv_stream_t *)&c->h)) {
        conn_close(c);
        return;
    }
    if (d->n_conns > MAX_CONNS || d->is_stopping) {
        respond_error(c, 503,
                      d->is_stopping ? "the daemon is stopping"
                                     : "too many connections: try again later");
        return;
    }
    http_parser_init(&c->parser, HTTP_REQUEST);
    c->parser.data = c;
    idle_restart(c);
    uv_read_start((uv_stream_t *)&c->h, on_alloc, on_read);
}

/* A socket left at our path is removed only if it is stale (nothing answers on it); a live
 * one belongs to another daemon (with another state directory but the same --socket) and is
 * never stolen; anything that is not a socket is not ours to remove. */
static int claim_socket_path(struct demqd *d)
{
    const char *path = d->cfg.socket_path;
    struct stat st;
    if (lstat(path, &st)) {
        if (errno == ENOENT)
            return 0;
        snprintf(d->errmsg, sizeof d->errmsg, "cannot stat '%s': %s", path, strerror(errno));
        return -errno;
    }
    if (!S_ISSOCK(st.st_mode)) {
        snprintf(d->errmsg, sizeof d->errmsg, "'%s' exists and is not a socket: not removing it",
                 path);
        return -EEXIST;
    }
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    snprintf(a.sun_path, sizeof a.sun_path, "%s", path);
    int rc = fd < 0 ? -errno : connect(fd, (struct sockaddr *)&a, sizeof a) ? -errno : 0;
    if (fd >= 0)
        close(fd);
    if (rc == 0) {
        snprintf(d->errmsg, sizeof d->errmsg,
                 "another daemon answers on '%s': not taking its socket (use another --socket)",
                 path);
        return -EADDRINUSE;
    }
    if (rc != -ECONNREFUSED) {
        snprintf(d->errmsg, sizeof d->errmsg, "cannot tell whether '%s' is in use: %s", path,
                 strerror(-rc));
        return rc;
    }
    if (unlink(path) && errno != ENOENT) { /* stale */
        snprintf(d->errmsg, sizeof d->errmsg, "cannot remove the stale socket '%s': %s", path,
                 strerror(errno));
        return -errno;
    }
    return 0;
}

/* The listening socket, bound here rather than by uv_pipe_bind: libuv unlinks the path of a
 * pipe it bound when the handle closes, and by then the path may be another daemon's. The
 * socket is created owner-only (umask around bind) and then chmod'ed, so it is never
 * reachable by others, even for a moment. Its descriptor, or -errno. */
static int bind_socket(const char *path)
{
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0)
        return -errno;
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    snprintf(a.sun_path, sizeof a.sun_path, "%s", path);
    mode_t old = umask(0077);
    int rc = bind(fd, (struct sockaddr *)&a, sizeof a) ? -errno : 0;
    umask(old);
    if (!rc && chmod(path, 0600))
        rc = -errno;
    if (rc) {
        close(fd);
        return rc;
    }
    return fd;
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
    int rc = claim_socket_path(d);
    if (rc)
        return rc;
    uv_pipe_init(d->loop, &d->server, 0);
    d->server.data = d;
    rc = bind_socket(d->cfg.socket_path);
    if (rc >= 0)
        rc = uv_pipe_open(&d->server, rc);
    struct stat st;
    if (!rc && lstat(d->cfg.socket_path, &st) == 0) {
        d->socket_dev = st.st_dev;
        d->socket_ino = st.st_ino;
        d->socket_ctime = st.st_ctim;
    }
    if (!rc)
        rc = uv_listen((uv_stream_t *)&d->server, 128, on_connection);
    if (rc)
        snprintf(d->errmsg, sizeof d->errmsg, "cannot listen on '%s': %s", d->cfg.socket_path,
                 uv_strerror(rc));
    return rc;
}

/* Only our own socket is removed: the path may have been claimed since by another daemon.
 * Inode numbers are reused at once, so the change time (set by the chmod after our bind) is
 * compared too. */
void demqd_http_stop(struct demqd *d)
{
    if (!uv_is_closing((uv_handle_t *)&d->server))
        uv_close((uv_handle_t *)&d->server, NULL);
    struct stat st;
    if (d->socket_ino && lstat(d->cfg.socket_path, &st) == 0 && st.st_dev == d->socket_dev &&
        st.st_ino == d->socket_ino && st.st_ctim.tv_sec == d->socket_ctime.tv_sec &&
        st.st_ctim.tv_nsec == d->socket_ctime.tv_nsec)
        unlink(d->cfg.socket_path);
}
