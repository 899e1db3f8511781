/* watch.c - demq watch: progress bars per job and overall, redrawn in place on a terminal, one
 * line per change otherwise, until no watched job is queued or running. A daemon that stops
 * answering once it has answered is waited for (a restart). It only reads the list of jobs;
 * it changes nothing. */
#include "demq.h"

#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

struct watch {
    const char *sweep;
    int is_tty, max_rows, n_lines;
    int is_down;  /* the daemon has stopped answering */
    json_t *last; /* key -> "state cycle" last printed (not a terminal) */
};

struct totals {
    long long done, total, n_finished, n_active;
    double eta_max;
    int n_hidden, n_jamming; /* jobs jamming: their ETA is the jam's, the shear comes after */
};

static void bar(char *out, size_t width, double frac)
{
    size_t full = (size_t)(frac * (double)width + 0.5);
    if (full > width)
        full = width;
    for (size_t i = 0; i < width; i++)
        out[i] = i < full ? '#' : '.';
    out[width] = 0;
}

/* the jam's progress record of a running job, or NULL (schema/job.md: state "jamming") */
static json_t *jam_progress(json_t *j)
{
    json_t *p = json_object_get(j, "progress");
    return !strcmp(demq_str(j, "state"), "running") &&
                   !strcmp(demq_str(p, "state"), DEMQ_PROGRESS_JAMMING)
               ? p
               : NULL;
}

/* "jamming, pressure 0.0031 of 0.004, 40% of the jam" */
static void jam_text(json_t *p, char *out, size_t cap)
{
    snprintf(out, cap, "jamming, pressure %.2g of %.2g, %.0f%% of the jam", demq_num(p, "pressure"),
             demq_num(p, "target_pressure"), 100.0 * demq_num(p, "fraction"));
}

/* a line for one job when it changed (not a terminal); a jam at each tenth of its way */
static void print_change(struct watch *w, json_t *j, long long done, long long total,
                         const char *eta)
{
    char now[64], jam[128] = "";
    json_t *p = jam_progress(j);
    snprintf(now, sizeof now, "%s %lld %d", demq_shown_state(j), done,
             p ? (int)(10.0 * demq_num(p, "fraction")) : -1);
    if (!strcmp(now, demq_str(w->last, demq_str(j, "key"))))
        return;
    if (p)
        jam_text(p, jam, sizeof jam);
    printf("job %lld mu %g Gamma %g seed %lld: %s%s%s, cycle %lld/%lld, ETA %s%s\n",
           demq_int(j, "id"), demq_num(j, "mu"), demq_num(j, "gamma"), demq_int(j, "seed"),
           demq_shown_state(j), p ? ", " : "", jam, done, total, eta, p ? " (of the jam)" : "");
    json_object_set_new(w->last, demq_str(j, "key"), json_string(now));
}

static void watch_job(struct watch *w, json_t *j, struct totals *t, int is_crowded)
{
    long long done, total;
    demq_job_cycles(j, &done, &total);
    const char *st = demq_str(j, "state");
    t->done += done;
    t->total += total;
    t->n_finished += demq_is_done_state(st);
    t->n_active += !strcmp(st, "queued") || !strcmp(st, "running");
    double eta = !strcmp(st, "running") ? demq_num(json_object_get(j, "progress"), "eta_s") : -1;
    if (eta > t->eta_max)
        t->eta_max = eta;
    json_t *jp = jam_progress(j);
    t->n_jamming += jp != NULL;
    char b[32], e[32];
    /* a jamming job's bar is its jam's (the cycles have not started) */
    bar(b, 20, jp ? demq_num(jp, "fraction") : total ? (double)done / (double)total : 0);
    demq_fmt_eta(e, sizeof e, eta);
    if (!w->is_tty) {
        print_change(w, j, done, total, e);
    } else if (is_crowded && (demq_is_done_state(st) || w->n_lines >= w->max_rows)) {
        t->n_hidden++;
    } else if (jp) {
        char jam[128];
        jam_text(jp, jam, sizeof jam);
        printf("%5lld mu %-6.3g Gamma %-6.3g seed %-4lld %-10s [%s] %s, ETA %s\n",
               demq_int(j, "id"), demq_num(j, "mu"), demq_num(j, "gamma"), demq_int(j, "seed"),
               demq_shown_state(j), b, jam, e);
        w->n_lines++;
    } else {
        printf("%5lld mu %-6.3g Gamma %-6.3g seed %-4lld %-10s [%s] %lld/%lld ETA %s\n",
               demq_int(j, "id"), demq_num(j, "mu"), demq_num(j, "gamma"), demq_int(j, "seed"),
               demq_shown_state(j), b, done, total, e);
        w->n_lines++;
    }
}

static void print_total(struct watch *w, const struct totals *t, size_t n, int is_over)
{
    char b[64], e[32];
    bar(b, 40, t->total ? (double)t->done / (double)t->total : 0);
    demq_fmt_eta(e, sizeof e, t->eta_max);
    if (w->is_tty && t->n_hidden) {
        printf("      (%d more jobs, finished or below)\n", t->n_hidden);
        w->n_lines++;
    }
    if (w->is_tty || is_over) {
        printf("%s%s: %lld/%zu jobs finished [%s] %lld/%lld cycles, ETA %s%s\n",
               w->sweep ? "sweep " : "all jobs", w->sweep ? w->sweep : "", t->n_finished, n, b,
               t->done, t->total, e, t->n_jamming ? " or more (jobs still jamming)" : "");
        w->n_lines++;
    }
    if (is_over && t->n_finished < (long long)n)
        printf("(%lld held: 'demq release' them to go on)\n", (long long)n - t->n_finished);
    fflush(stdout);
}

/* one drawing; *is_over when no job is queued or running */
static int watch_once(struct demq_ctx *ctx, struct watch *w, int *is_over)
{
    const struct demq_filter f = {.sweep = w->sweep};
    json_t *jobs;
    int rc = demq_list_jobs(ctx, &f, &jobs);
    if (rc)
        return rc;
    if (!json_array_size(jobs)) {
        fprintf(stderr, "demq: no jobs%s%s to watch; submit some with 'demq sweep'\n",
                w->sweep ? " in sweep " : "", w->sweep ? w->sweep : "");
        json_decref(jobs);
        return DEMQ_RC_FAILED;
    }
    if (w->is_tty && w->n_lines)
        printf("\033[%dA\033[J", w->n_lines); /* back to the top of the last drawing */
    w->n_lines = 0;
    /* a drawing taller than the terminal cannot be redrawn in place: then only the jobs not
     * finished are drawn, as many as fit, and a count of the others */
    struct totals t = {.eta_max = -1};
    const int is_crowded = (int)json_array_size(jobs) > w->max_rows;
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j) watch_job(w, j, &t, is_crowded);
    *is_over = t.n_active == 0;
    print_total(w, &t, json_array_size(jobs), *is_over);
    json_decref(jobs);
    return 0;
}

/* The daemon stopped answering after it had answered (a restart, a crash): say so once, wait
 * for it, and say when it is back. A long sweep outlives many daemons. */
static void note_outage(const struct demq_ctx *ctx, struct watch *w, int is_down)
{
    if (is_down && !w->is_down)
        fprintf(stderr,
                "demq: the daemon at '%s' is not answering; waiting for it to come back "
                "(Ctrl-C stops watching)\n",
                ctx->socket);
    else if (!is_down && w->is_down)
        fprintf(stderr, "demq: the daemon answers again\n");
    if (is_down)
        w->n_lines = 0; /* the message broke the drawing: the next one starts below it */
    w->is_down = is_down;
}

int demq_watch(struct demq_ctx *ctx, const char *sweep, double interval_s)
{
    struct watch w = {.sweep = sweep, .is_tty = isatty(1), .max_rows = 40};
    struct winsize ws = {0};
    if (w.is_tty && !ioctl(1, TIOCGWINSZ, &ws) && ws.ws_row > 4)
        w.max_rows = ws.ws_row - 3;
    w.last = json_object();
    int rc, is_over = 0;
    for (;;) {
        rc = watch_once(ctx, &w, &is_over);
        if (rc == DEMQ_RC_NO_DAEMON && ctx->is_quiet_unreachable) {
            note_outage(ctx, &w, 1);
            demq_sleep_ms(interval_s < 1 ? 1000 : (long)(interval_s * 1000));
            continue;
        }
        if (rc || is_over)
            break;
        note_outage(ctx, &w, 0);
        ctx->is_quiet_unreachable = 1; /* it has answered: from now on, wait for it */
        demq_sleep_ms((long)(interval_s * 1000));
    }
    if (!rc)
        note_outage(ctx, &w, 0);
    ctx->is_quiet_unreachable = 0;
    json_decref(w.last);
    return rc;
}

int demq_cmd_watch(struct demq_ctx *ctx, int argc, char **argv)
{
    const char *sweep = NULL, *interval = NULL;
    const struct demq_opt opts[] = {
        {"sweep", DEMQ_OPT_STR, &sweep}, {"interval", DEMQ_OPT_STR, &interval}, DEMQ_OPT_END};
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, opts, 0, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    double interval_s = 1;
    if (interval && (demq_parse_real(interval, &interval_s) || interval_s < 0.05))
        return demq_usage_error(ctx, "--interval: give seconds, at least 0.05");
    return demq_watch(ctx, sweep, interval_s);
}
