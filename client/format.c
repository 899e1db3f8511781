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
    /* jamming is part of starting: ls --state starting lists it; show says how far it is */
    if (!strcmp(demq_str(j, "state"), "running") &&
        (!strcmp(p, DEMQ_PROGRESS_STARTING) || !strcmp(p, DEMQ_PROGRESS_JAMMING)))
        return "starting";
    return demq_str(j, "state");
}

/* ---- the job table: columns by name (ls --format) --------------------------------------- */

static void cell_cycles(json_t *j, char *out, size_t cap)
{
    long long done, total;
    demq_job_cycles(j, &done, &total);
    if (total)
        snprintf(out, cap, "%lld/%lld", done, total);
    else
        snprintf(out, cap, "%lld/-", done);
}

static void cell_phi(json_t *j, char *out, size_t cap)
{
    double ph = demq_num(json_object_get(j, "progress"), "phi");
    snprintf(out, cap, isnan(ph) ? "-" : "%.4f", ph);
}

static void cell_rate(json_t *j, char *out, size_t cap)
{
    double r = demq_num(json_object_get(j, "progress"), "steps_per_s");
    snprintf(out, cap, isnan(r) || !strcmp(demq_str(j, "state"), "succeeded") ? "-" : "%.0f/s", r);
}

static void cell_eta(json_t *j, char *out, size_t cap)
{
    const int is_running = !strcmp(demq_str(j, "state"), "running");
    demq_fmt_eta(out, cap, is_running ? demq_num(json_object_get(j, "progress"), "eta_s") : -1);
}

static void cell_sweeps(json_t *j, char *out, size_t cap)
{
    size_t i, n = 0;
    json_t *s;
    out[0] = 0;
    json_array_foreach(json_object_get(j, "sweeps"), i, s)
    {
        int k = snprintf(out + n, cap - n, "%s%s", i ? "," : "", json_string_value(s));
        if (k < 0 || (size_t)k >= cap - n)
            break;
        n += (size_t)k;
    }
    if (!out[0])
        snprintf(out, cap, "-");
}

static void cell_executor(json_t *j, char *out, size_t cap)
{
    const char *e = json_string_value(json_object_get(j, "executor"));
    snprintf(out, cap, "%s", e ? e : "-");
}

/* the last attempt's Slurm job id and node (schema/api.md: the job's "slurm") */
static void cell_slurm(json_t *j, char *out, size_t cap)
{
    json_t *id = json_object_get(json_object_get(j, "slurm"), "job_id");
    if (json_is_integer(id))
        snprintf(out, cap, "%lld", (long long)json_integer_value(id));
    else
        snprintf(out, cap, "-");
}

static void cell_node(json_t *j, char *out, size_t cap)
{
    const char *n = json_string_value(json_object_get(json_object_get(j, "slurm"), "node"));
    snprintf(out, cap, "%s", n && n[0] ? n : "-");
}

static void cell_state(json_t *j, char *out, size_t cap)
{
    snprintf(out, cap, "%s", demq_shown_state(j));
}

static void cell_key(json_t *j, char *out, size_t cap)
{
    snprintf(out, cap, "%s", demq_str(j, "key"));
}

/* a number field: an integer as it is, a real with 4 significant digits */
static void cell_field(json_t *j, const char *field, char *out, size_t cap)
{
    json_t *v = json_object_get(j, field);
    if (json_is_integer(v))
        snprintf(out, cap, "%lld", (long long)json_integer_value(v));
    else if (json_is_number(v))
        snprintf(out, cap, "%.4g", json_number_value(v));
    else
        snprintf(out, cap, "-");
}

struct column {
    const char *name, *title, *field; /* field: a job field shown by cell_field */
    int width;                        /* < 0: left-aligned */
    void (*cell)(json_t *job, char *out, size_t cap);
};

static const struct column columns[] = {
    {"id", "id", "id", 5, NULL},
    {"key", "key", NULL, -16, cell_key},
    {"mu", "mu", "mu", -8, NULL},
    {"gamma", "Gamma", "gamma", -8, NULL},
    {"seed", "seed", "seed", 5, NULL},
    {"state", "state", NULL, -10, cell_state},
    {"cycles", "cycle/total", NULL, 11, cell_cycles},
    {"phi", "phi", NULL, -7, cell_phi},
    {"rate", "rate", NULL, 9, cell_rate},
    {"eta", "ETA", NULL, 6, cell_eta},
    {"priority", "prio", "priority", 5, NULL},
    {"sweep", "sweep", NULL, -12, cell_sweeps},
    {"n", "N", "n", 7, NULL},
    {"pressure", "pressure", "pressure", -8, NULL},
    {"inertial", "I", "inertial_number", -8, NULL},
    {"attempts", "attempts", "attempts", 8, NULL},
    {"failures", "failures", "failures", 8, NULL},
    {"executor", "executor", NULL, -8, cell_executor},
    {"slurm", "slurm", NULL, 9, cell_slurm},
    {"node", "node", NULL, -10, cell_node},
};
#define N_COLUMNS (sizeof columns / sizeof columns[0])

void demq_table_default(struct demq_table *t)
{
    t->n = 0;
    for (int c = 0; c < 12; c++) /* id ... sweep */
        t->col[t->n++] = c;
}

int demq_table_parse(struct demq_table *t, const char *spec, char *bad, size_t cap)
{
    t->n = 0;
    for (const char *p = spec; *p;) {
        size_t len = strcspn(p, ","), c = 0;
        while (c < N_COLUMNS &&
               (strlen(columns[c].name) != len || strncmp(columns[c].name, p, len)))
            c++;
        if (c == N_COLUMNS || t->n == DEMQ_TABLE_MAX) {
            snprintf(bad, cap, "%.*s", (int)len, p);
            return -1;
        }
        t->col[t->n++] = (int)c;
        p += len + (p[len] == ',');
    }
    return t->n ? 0 : (snprintf(bad, cap, "%s", spec), -1);
}

const char *demq_table_names(void)
{
    return "id, key, mu, gamma, seed, state, cycles, phi, rate, eta, priority, sweep, n, "
           "pressure, inertial, attempts, failures";
}

/* the cells of a row, separated by two spaces; the last one is not padded */
static void print_cells(const struct demq_table *t, char cells[][128])
{
    for (int k = 0; k < t->n; k++) {
        const int w = columns[t->col[k]].width, is_last = k == t->n - 1;
        if (w < 0 && is_last)
            printf("%s", cells[k]);
        else
            printf(w < 0 ? "%-*s" : "%*s", w < 0 ? -w : w, cells[k]);
        printf("%s", is_last ? "\n" : "  ");
    }
}

void demq_print_header(const struct demq_table *t)
{
    char cells[DEMQ_TABLE_MAX][128];
    for (int k = 0; k < t->n; k++)
        snprintf(cells[k], sizeof cells[k], "%s", columns[t->col[k]].title);
    print_cells(t, cells);
}

void demq_print_row(const struct demq_table *t, json_t *j)
{
    char cells[DEMQ_TABLE_MAX][128];
    for (int k = 0; k < t->n; k++) {
        const struct column *c = &columns[t->col[k]];
        if (c->cell)
            c->cell(j, cells[k], sizeof cells[k]);
        else
            cell_field(j, c->field, cells[k], sizeof cells[k]);
    }
    print_cells(t, cells);
}

int demq_job_dir(char *out, size_t cap, const char *state_dir, json_t *job)
{
    const char *dir = json_string_value(json_object_get(job, "dir")), *key = demq_str(job, "key");
    if (dir) {
        if ((size_t)snprintf(out, cap, "%s", dir) < cap)
            return 0;
        fprintf(stderr, "demq: job %s's directory '%s' is too long\n", key, dir);
        return DEMQ_RC_FAILED;
    }
    char jobs[PATH_MAX];
    if (demq_path_join(jobs, sizeof jobs, state_dir, "jobs") ||
        demq_path_join(out, cap, jobs, key)) {
        fprintf(stderr, "demq: the state directory's path '%s' is too long\n", state_dir);
        return DEMQ_RC_FAILED;
    }
    return 0;
}
