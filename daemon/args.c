/* args.c - the command line of an attempt's engine, the same for every executor: the whole
 * parameter set on every attempt (the engine checks it against params.json when it resumes:
 * 65 on a conflict, so a job directory can never silently run different parameters), reals
 * with 17 digits (the engine reads the same doubles). A builder with a fixed capacity: an
 * argument that does not fit marks it full, and the caller refuses to run it. */
#include <stdarg.h>
#include <stdio.h>

#include "demqd.h"

void demqd_args_init(struct demqd_args *a)
{
    a->n = 0;
    a->is_full = 0;
    a->n_text = 0;
    a->argv[0] = NULL;
}

void demqd_arg(struct demqd_args *a, const char *s)
{
    if (a->n >= DEMQD_ARGS_MAX) {
        a->is_full = 1;
        return;
    }
    a->argv[a->n++] = (char *)s;
    a->argv[a->n] = NULL;
}

void demqd_argf(struct demqd_args *a, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    size_t room = sizeof a->text - a->n_text;
    int len = vsnprintf(a->text + a->n_text, room, fmt, ap);
    va_end(ap);
    if (len < 0 || (size_t)len >= room) {
        a->is_full = 1;
        return;
    }
    demqd_arg(a, a->text + a->n_text);
    a->n_text += (size_t)len + 1;
}

static void opt_real(struct demqd_args *a, const char *opt, double x)
{
    demqd_arg(a, opt);
    demqd_argf(a, "%.17g", x);
}

static void opt_uint(struct demqd_args *a, const char *opt, unsigned long long u)
{
    demqd_arg(a, opt);
    demqd_argf(a, "%llu", u);
}

void demqd_args_job(struct demqd *d, struct demqd_args *a, const struct demqd_claim *c)
{
    opt_real(a, "--mu", c->p.mu);
    opt_real(a, "--gamma", c->p.gamma);
    opt_uint(a, "--seed", c->p.seed);
    opt_uint(a, "--n", c->p.n);
    opt_real(a, "--pressure", c->p.pressure);
    opt_real(a, "--inertial-number", c->p.inertial_number);
    if (c->p.cycles)
        opt_uint(a, "--cycles", c->p.cycles);
    else
        opt_real(a, "--strain", c->p.strain);
    if (c->p.hires_text) {
        demqd_arg(a, "--hires-cycles");
        demqd_argf(a, "%s", c->p.hires_text);
    }
    if (c->p.packing) {
        demqd_arg(a, "--packing");
        demqd_argf(a, "%s", c->p.packing);
    }
    opt_real(a, "--progress-interval", d->cfg.progress_interval_s);
    if (d->cfg.checkpoint_min_wall_s >= 0)
        opt_real(a, "--checkpoint-min-wall", d->cfg.checkpoint_min_wall_s);
}
