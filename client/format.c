/* format.c - what people read: numbers as they read back, ETAs, the job table of ls and the
 * quickstart, and reading fields of the API's JSON without caring whether they are there. */
#include "demq.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void demq_print_json(json_t *j)
{
    char *s = json_dumps(j, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    if (s)
        printf("%s\n", s);
    free(s);
}

double demq_num(json_t *o, const char *k)
{
    json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

const char *demq_str(json_t *o, const char *k)
{
    const char *s = json_string_value(json_object_get(o, k));
    return s ? s : "";
}

long long demq_int(json_t *o, const char *k)
{
    return (long long)json_integer_value(json_object_get(o, k));
}

void demq_fprint_real(FILE *f, double x)
{
    char b[64];
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(b, sizeof b, "%.*g", prec, x);
        if (strtod(b, NULL) == x)
            break;
    }
    fprintf(f, "%s", b);
}

void demq_fmt_eta(char *out, size_t cap, double s)
{
    if (!(s >= 0))
        snprintf(out, cap, "-");
    else if (s < 100)
        snprintf(out, cap, "%.0fs", s);
    else if (s < 6000)
        snprintf(out, cap, "%.0fm", s / 60);
    else if (s < 360000)
        snprintf(out, cap, "%.1fh", s / 3600);
    else
        snprintf(out, cap, "%.0fd", s / 86400);
}

int demq_is_done_state(const char *s)
{
    return !strcmp(s, "succeeded") || !strcmp(s, "failed") || !strcmp(s, "cancelled");
}

void demq_job_cycles(json_t *j, long long *done, long long *total)
{
    json_t *p = json_object_get(j, "progress");
    *done = demq_int(p, "cycle");
    *total = demq_int(p, "cycles");
    if (!*total)
        *total = demq_int(j, "cycles");
    if (!strcmp(demq_str(j, "state"), "succeeded") && *total)
        *done = *total;
}

const char *demq_shown_state(json_t *j)
{
    const char *p = demq_str(json_object_get(j, "progress"), "state");
    if (!strcmp(demq_str(j, "state"), "running") && !strcmp(p, DEMQ_PROGRESS_STARTING))
        return "starting";
    return demq_str(j, "state");
}

void demq_print_row(json_t *j)
{
    json_t *p = json_object_get(j, "progress");
    long long done, total;
    demq_job_cycles(j, &done, &total);
    char cyc[64], eta[32], phi[32], rate[32];
    if (total)
        snprintf(cyc, sizeof cyc, "%lld/%lld", done, total);
    else
        snprintf(cyc, sizeof cyc, "%lld/-", done);
    const int is_running = !strcmp(demq_str(j, "state"), "running");
    double ph = demq_num(p, "phi"), r = demq_num(p, "steps_per_s");
    snprintf(phi, sizeof phi, isnan(ph) ? "-" : "%.4f", ph);
    snprintf(rate, sizeof rate,
             isnan(r) || !strcmp(demq_str(j, "state"), "succeeded") ? "-" : "%.0f/s", r);
    demq_fmt_eta(eta, sizeof eta, is_running ? demq_num(p, "eta_s") : -1);
    printf("%5lld  %-16s  %-8.4g %-8.4g %5lld  %-10s %11s  %-7s %9s %6s\n", demq_int(j, "id"),
           demq_str(j, "key"), demq_num(j, "mu"), demq_num(j, "gamma"), demq_int(j, "seed"),
           demq_shown_state(j), cyc, phi, rate, eta);
}

void demq_print_header(void)
{
    printf("%5s  %-16s  %-8s %-8s %5s  %-10s %11s  %-7s %9s %6s\n", "id", "key", "mu", "Gamma",
           "seed", "state", "cycle/total", "phi", "rate", "ETA");
}

int demq_job_dir(char *out, size_t cap, const char *state_dir, const char *key)
{
    char jobs[PATH_MAX];
    if (demq_path_join(jobs, sizeof jobs, state_dir, "jobs") ||
        demq_path_join(out, cap, jobs, key)) {
        fprintf(stderr, "demq: the state directory's path '%s' is too long\n", state_dir);
        return DEMQ_RC_FAILED;
    }
    return 0;
}
