/* child.c - a short-lived command of an executor (squeue, sbatch, scancel) run through libuv,
 * never blocking the loop: its stdout and stderr are read from pipes into memory, a timer
 * kills it if it hangs (a controller that does not answer), and one callback reports its end.
 * It knows nothing of Slurm or jobs.
 *
 * Handle lifetimes. A struct demqd_child owns four handles: the process, the stdout and stderr
 * pipes and the timer. The pipes and the timer are initialised before uv_spawn and the process
 * handle by it (even when it fails), so every path closes all four, and the struct is freed in
 * the close callback of the last one. The end is reported once the process has exited (exit
 * callback) AND both pipes are at EOF: only then is all output read. The process handle is
 * closed in its exit callback, never before. A failed uv_spawn never calls the exit callback:
 * then all four are closed at once and the caller hears of it from the return value only. */
#include "child.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "demqd.h"

#define OUT_MAX (256u << 20)

static void closed(uv_handle_t *h)
{
    struct demqd_child *c = h->data;
    if (--c->n_open == 0) {
        free(c->buf);
        free(c);
    }
}

static void close_all(struct demqd_child *c)
{
    uv_handle_t *hs[4] = {(uv_handle_t *)&c->proc, (uv_handle_t *)&c->out_pipe,
                          (uv_handle_t *)&c->err_pipe, (uv_handle_t *)&c->timer};
    for (int i = 0; i < 4; i++)
        if (!uv_is_closing(hs[i]))
            uv_close(hs[i], closed);
}

static void unlink_child(struct demqd_child *c)
{
    for (struct demqd_child **p = c->list; p && *p; p = &(*p)->next)
        if (*p == c) {
            *p = c->next;
            return;
        }
}

/* both pipes at EOF and the process gone: report, then close everything */
static void maybe_done(struct demqd_child *c)
{
    if (!c->has_exited || c->n_eof < 2)
        return;
    uv_timer_stop(&c->timer);
    unlink_child(c);
    if (c->buf) /* allocated but maybe never written: terminated here */
        c->buf[c->n_out] = 0;
    c->out = c->buf ? c->buf : (char *)"";
    c->err[c->n_err] = 0;
    c->done(c);
    close_all(c);
}

static void on_exit_cb(uv_process_t *p, int64_t exit_status, int term_signal)
{
    struct demqd_child *c = p->data;
    c->has_exited = 1;
    c->status = term_signal ? -1 : (int)exit_status;
    c->term_signal = term_signal;
    maybe_done(c);
}

static void alloc_out(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct demqd_child *c = h->data;
    if (c->cap_out - c->n_out < 65536 + 1 && c->cap_out < OUT_MAX) {
        size_t cap = c->cap_out ? 2 * c->cap_out : 131072;
        char *b = realloc(c->buf, cap);
        if (b) {
            c->buf = b;
            c->cap_out = cap;
        }
    }
    (void)suggested;
    static char sink[4096]; /* output beyond OUT_MAX (or no memory): read and dropped */
    size_t room = c->cap_out > c->n_out + 1 ? c->cap_out - c->n_out - 1 : 0;
    *buf = room ? uv_buf_init(c->buf + c->n_out, (unsigned)room) : uv_buf_init(sink, sizeof sink);
    c->is_overflow |= !room;
}

static void alloc_err(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct demqd_child *c = h->data;
    static char sink[4096]; /* stderr beyond what is kept: read and dropped */
    (void)suggested;
    size_t room = DEMQD_CHILD_ERR_MAX - c->n_err;
    *buf = room ? uv_buf_init(c->err + c->n_err, (unsigned)room) : uv_buf_init(sink, sizeof sink);
}

static void read_cb(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf, int is_out)
{
    struct demqd_child *c = s->data;
    if (nread < 0) {
        uv_read_stop(s);
        c->n_eof++;
        maybe_done(c);
        return;
    }
    if (is_out && buf->base == c->buf + c->n_out) {
        c->n_out += (size_t)nread;
        c->buf[c->n_out] = 0;
    } else if (!is_out && buf->base == c->err + c->n_err) {
        c->n_err += (size_t)nread;
    }
}

static void on_out(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    read_cb(s, nread, buf, 1);
}

static void on_err(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    read_cb(s, nread, buf, 0);
}

static void on_timeout(uv_timer_t *t)
{
    struct demqd_child *c = t->data;
    c->is_timed_out = 1;
    demqd_child_kill(c);
}

void demqd_child_kill(struct demqd_child *c)
{
    if (!c->has_exited)
        uv_process_kill(&c->proc, SIGKILL);
}

static struct demqd_child *child_new(uv_loop_t *loop, demqd_child_done done, void *data)
{
    struct demqd_child *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->done = done;
    c->data = data;
    c->started_at = demqd_now();
    uv_pipe_init(loop, &c->out_pipe, 0);
    uv_pipe_init(loop, &c->err_pipe, 0);
    uv_timer_init(loop, &c->timer);
    c->proc.data = c->out_pipe.data = c->err_pipe.data = c->timer.data = c;
    c->n_open = 4; /* the process handle too: uv_spawn initialises it even when it fails */
    return c;
}

int demqd_child_start(uv_loop_t *loop, char *const argv[], double timeout_s, demqd_child_done done,
                      void *data, struct demqd_child **list, struct demqd_child **out, char *msg,
                      size_t n_msg)
{
    struct demqd_child *c = child_new(loop, done, data);
    if (!c) {
        snprintf(msg, n_msg, "cannot run '%s': out of memory", argv[0]);
        return -ENOMEM;
    }
    uv_stdio_container_t stdio[3] = {
        {.flags = UV_IGNORE},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&c->out_pipe},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&c->err_pipe}};
    uv_process_options_t opt = {.exit_cb = on_exit_cb,
                                .file = argv[0],
                                .args = (char **)argv,
                                .stdio_count = 3,
                                .stdio = stdio};
    int rc = uv_spawn(loop, &c->proc, &opt);
    if (rc) {
        snprintf(msg, n_msg, "cannot run '%s': %s", argv[0], uv_strerror(rc));
        close_all(c);
        return rc;
    }
    /* a pipe that cannot be read counts as at its end (its output is lost, not waited for) */
    c->n_eof += uv_read_start((uv_stream_t *)&c->out_pipe, alloc_out, on_out) != 0;
    c->n_eof += uv_read_start((uv_stream_t *)&c->err_pipe, alloc_err, on_err) != 0;
    uv_timer_start(&c->timer, on_timeout, (uint64_t)(timeout_s * 1000.0), 0);
    c->list = list;
    if (list) {
        c->next = *list;
        *list = c;
    }
    if (out)
        *out = c;
    return 0;
}
