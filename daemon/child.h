/* child.h - one short command (squeue, sbatch, scancel) run through libuv with its output
 * collected (child.c). */
#ifndef DEMQD_CHILD_H
#define DEMQD_CHILD_H

#include <stddef.h>
#include <stdint.h>
#include <uv.h>

struct demqd_child;
/* Called once, when the command has exited and both of its pipes are at their end: c->status
 * (the exit status, -1 if a signal ended it), c->term_signal, c->out / c->n_out (stdout, NUL
 * terminated), c->err (stderr, NUL terminated, at most DEMQD_CHILD_ERR_MAX bytes kept),
 * c->is_timed_out. c is freed after the callback returns. */
typedef void (*demqd_child_done)(struct demqd_child *c);

#define DEMQD_CHILD_ERR_MAX 4096

struct demqd_child {
    uv_process_t proc;
    uv_pipe_t out_pipe, err_pipe;
    uv_timer_t timer;
    demqd_child_done done;
    void *data;                /* the caller's */
    struct demqd_child **list; /* the caller's list of running children, or NULL */
    struct demqd_child *next;
    int n_open, n_eof, has_exited, is_timed_out, is_overflow;
    int status, term_signal;
    double started_at; /* demqd_now() */
    char *buf;         /* stdout, growing */
    size_t n_out, cap_out;
    char *out; /* = buf, NUL terminated, for the callback */
    size_t n_err;
    char err[DEMQD_CHILD_ERR_MAX + 1];
};

/* Runs argv (argv[0] looked up in PATH) with stdin from /dev/null, its stdout and stderr
 * read into memory (stdout up to 256 MiB), killed (SIGKILL) after timeout_s. On success the
 * child is linked into *list (if not NULL) until done, and *out points to it. -errno if it
 * could not be started (msg says why; nothing is called back). */
int demqd_child_start(uv_loop_t *loop, char *const argv[], double timeout_s, demqd_child_done done,
                      void *data, struct demqd_child **list, struct demqd_child **out, char *msg,
                      size_t n_msg);
/* SIGKILL now (the callback still comes, when it has exited) */
void demqd_child_kill(struct demqd_child *c);

#endif
