/* params.c - a job's parameters: the table of fields (name, option, range), their values from
 * JSON or command-line text, the checks across fields, the canonical form and key that are the
 * job's identity, and params.json. It decides nothing about queues or physics beyond the
 * ranges a job must respect. */
#include "contract.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define API DEMQ_PARAM_API
#define REQ DEMQ_PARAM_REQUIRED

/* The order is enum demq_param_id's. Ranges: P <= 0.1 keeps overlaps of the linear law small
 * (a larger P is no granular packing); a skin of more than 10 radii would list every disk. */
const struct demq_param demq_param_table[DEMQ_P_COUNT] = {
    {"mu", "--mu", "the friction coefficient mu", DEMQ_PARAM_REAL, API | REQ, 0.0, HUGE_VAL, 0, 1},
    {"gamma", "--gamma", "the strain amplitude Gamma", DEMQ_PARAM_REAL, API | REQ, 0.0, 1.0, 1, 0},
    {"seed", "--seed", "the seed", DEMQ_PARAM_COUNT, API | REQ, 0.0, 9223372036854775807.0, 0, 0},
    {"n", "--n", "the number of disks", DEMQ_PARAM_COUNT, API, DEMQ_N_MIN, DEMQ_N_MAX, 0, 0},
    {"pressure", "--pressure", "the pressure", DEMQ_PARAM_REAL, API, 0.0, 0.1, 1, 0},
    {"inertial_number", "--inertial-number", "the inertial number I", DEMQ_PARAM_REAL, API, 0.0,
     1.0, 1, 0},
    {"cycles", "--cycles", "the number of cycles", DEMQ_PARAM_COUNT, API, 1, DEMQ_CYCLES_MAX, 0, 0},
    {"strain", "--strain", "the accumulated strain", DEMQ_PARAM_REAL, API, 0.0, HUGE_VAL, 1, 1},
    {"hires_cycles", "--hires-cycles", "the high-resolution cycles", DEMQ_PARAM_CYCLES, API, 0, 0,
     0, 0},
    {"packing", "--packing", "the packing file", DEMQ_PARAM_PATH, API, 0, 0, 0, 0},
    {"barostat_time", "--barostat-time", "the barostat's response time", DEMQ_PARAM_REAL, 0, 0.0,
     HUGE_VAL, 0, 1},
    {"skin", "--skin", "the neighbour-list skin", DEMQ_PARAM_REAL, 0, 0.0, 10.0, 1, 0},
    {"segment_frames", "--segment-frames", "the frames per trajectory segment", DEMQ_PARAM_COUNT, 0,
     0, 1e9, 0, 0},
};

const struct demq_param *demq_param_by_name(const char *name)
{
    for (size_t i = 0; i < DEMQ_P_COUNT; i++)
        if (!strcmp(demq_param_table[i].name, name))
            return &demq_param_table[i];
    return NULL;
}

const struct demq_param *demq_param_by_option(const char *option)
{
    for (size_t i = 0; i < DEMQ_P_COUNT; i++)
        if (!strcmp(demq_param_table[i].option, option))
            return &demq_param_table[i];
    return NULL;
}

static enum demq_param_id id_of(const struct demq_param *def)
{
    return (enum demq_param_id)(def - demq_param_table);
}

void demq_job_params_init(struct demq_job_params *p)
{
    memset(p, 0, sizeof *p);
    p->mu = NAN;
    p->gamma = NAN;
    p->n = 5000;
    p->pressure = 4e-3;
    p->inertial_number = 2e-4;
    p->strain = DEMQ_DEFAULT_STRAIN;
    p->skin = 0.3;
}

void demq_job_params_release(struct demq_job_params *p)
{
    free(p->hires_text);
    free(p->hires);
    free(p->packing);
    p->hires_text = p->packing = NULL;
    p->hires = NULL;
    p->n_hires = 0;
}

static int dup_string(char **dst, const char *src)
{
    *dst = NULL;
    if (src && !(*dst = strdup(src)))
        return -ENOMEM;
    return 0;
}

int demq_job_params_copy(struct demq_job_params *dst, const struct demq_job_params *src)
{
    *dst = *src;
    dst->hires = NULL;
    int rc = dup_string(&dst->hires_text, src->hires_text);
    rc |= dup_string(&dst->packing, src->packing);
    if (!rc && src->n_hires) {
        dst->hires = malloc(src->n_hires * sizeof *dst->hires);
        if (dst->hires)
            memcpy(dst->hires, src->hires, src->n_hires * sizeof *dst->hires);
        else
            rc = -ENOMEM;
    }
    if (rc) {
        demq_job_params_release(dst);
        return -ENOMEM;
    }
    return 0;
}

static double *real_field(struct demq_job_params *p, enum demq_param_id id)
{
    switch (id) {
    case DEMQ_P_MU:
        return &p->mu;
    case DEMQ_P_GAMMA:
        return &p->gamma;
    case DEMQ_P_PRESSURE:
        return &p->pressure;
    case DEMQ_P_INERTIAL:
        return &p->inertial_number;
    case DEMQ_P_STRAIN:
        return &p->strain;
    case DEMQ_P_BAROSTAT_TIME:
        return &p->barostat_time;
    case DEMQ_P_SKIN:
        return &p->skin;
    default:
        return NULL;
    }
}

static uint64_t *count_field(struct demq_job_params *p, enum demq_param_id id)
{
    switch (id) {
    case DEMQ_P_SEED:
        return &p->seed;
    case DEMQ_P_N:
        return &p->n;
    case DEMQ_P_CYCLES:
        return &p->cycles;
    case DEMQ_P_SEGMENT_FRAMES:
        return &p->segment_frames;
    default:
        return NULL;
    }
}

/* "(0, 1]", ">= 0", "> 0" */
static void range_text(const struct demq_param *def, char *out, size_t size)
{
    if (isinf(def->hi))
        snprintf(out, size, "%s %.17g", def->is_lo_open ? ">" : ">=", def->lo);
    else
        snprintf(out, size, "in %c%.17g, %.17g%c", def->is_lo_open ? '(' : '[', def->lo, def->hi,
                 def->is_hi_open ? ')' : ']');
}

static int label_quoted(const char *label)
{
    return strncmp(label, "--", 2) != 0;
}

static int out_of_range(const struct demq_param *def, const char *label, const char *got, char *err,
                        size_t n_err)
{
    char range[96];
    range_text(def, range, sizeof range);
    const int q = label_quoted(label);
    snprintf(err, n_err, "%s%s%s must be %s, got %s (%s)", q ? "'" : "", label, q ? "'" : "", range,
             got, def->what);
    return -EDOM;
}

static int in_range(const struct demq_param *def, double x)
{
    return (def->is_lo_open ? x > def->lo : x >= def->lo) &&
           (def->is_hi_open ? x < def->hi : x <= def->hi);
}

static int set_real(struct demq_job_params *p, const struct demq_param *def, const char *label,
                    double x, char *err, size_t n_err)
{
    if (!isfinite(x) || !in_range(def, x)) {
        char got[40];
        snprintf(got, sizeof got, "%.17g", x);
        return out_of_range(def, label, got, err, n_err);
    }
    *real_field(p, id_of(def)) = x;
    if (id_of(def) == DEMQ_P_STRAIN)
        p->has_strain = 1;
    return 0;
}

static int set_count(struct demq_job_params *p, const struct demq_param *def, const char *label,
                     uint64_t v, char *err, size_t n_err)
{
    if (!((double)v >= def->lo && (double)v <= def->hi)) {
        char got[32];
        snprintf(got, sizeof got, "%llu", (unsigned long long)v);
        return out_of_range(def, label, got, err, n_err);
    }
    *count_field(p, id_of(def)) = v;
    return 0;
}

static int set_cycles(struct demq_job_params *p, const char *label, const char *text, char *err,
                      size_t n_err)
{
    uint64_t *list;
    size_t n;
    char why[160];
    int rc = demq_cycles_parse(text, &list, &n, why, sizeof why);
    if (rc) {
        const int q = label_quoted(label);
        snprintf(err, n_err, "%s%s%s expects cycles and ranges like 10,100-102: %s", q ? "'" : "",
                 label, q ? "'" : "", why);
        return rc;
    }
    char *copy = strdup(text);
    if (!copy) {
        free(list);
        return -ENOMEM;
    }
    free(p->hires);
    free(p->hires_text);
    p->hires = list;
    p->n_hires = n;
    p->hires_text = copy;
    return 0;
}

static int set_path(struct demq_job_params *p, const char *label, const char *text, size_t len,
                    char *err, size_t n_err)
{
    if (len == 0 || len >= 4096 || strlen(text) != len) {
        const int q = label_quoted(label);
        snprintf(err, n_err, "%s%s%s must be a file name", q ? "'" : "", label, q ? "'" : "");
        return -EINVAL;
    }
    char *copy = strdup(text);
    if (!copy)
        return -ENOMEM;
    free(p->packing);
    p->packing = copy;
    return 0;
}

int demq_job_params_set_json(struct demq_job_params *p, const struct demq_param *def,
                             const char *label, json_t *v, char *err, size_t n_err)
{
    const int q = label_quoted(label);
    int rc;
    switch (def->kind) {
    case DEMQ_PARAM_REAL:
        if (!json_is_number(v)) {
            snprintf(err, n_err, "%s%s%s must be a number", q ? "'" : "", label, q ? "'" : "");
            return -EINVAL;
        }
        rc = set_real(p, def, label, json_number_value(v), err, n_err);
        break;
    case DEMQ_PARAM_COUNT:
        if (!json_is_integer(v) || json_integer_value(v) < 0) {
            char range[96];
            range_text(def, range, sizeof range);
            snprintf(err, n_err, "%s%s%s must be an integer %s", q ? "'" : "", label, q ? "'" : "",
                     range);
            return -EINVAL;
        }
        rc = set_count(p, def, label, (uint64_t)json_integer_value(v), err, n_err);
        break;
    case DEMQ_PARAM_CYCLES:
    case DEMQ_PARAM_PATH:
        if (!json_is_string(v)) {
            snprintf(err, n_err, "%s%s%s must be a string", q ? "'" : "", label, q ? "'" : "");
            return -EINVAL;
        }
        rc = def->kind == DEMQ_PARAM_CYCLES
                 ? set_cycles(p, label, json_string_value(v), err, n_err)
                 : set_path(p, label, json_string_value(v), json_string_length(v), err, n_err);
        break;
    default:
        return -EINVAL;
    }
    if (!rc)
        p->given |= 1u << id_of(def);
    return rc;
}

int demq_job_params_set_text(struct demq_job_params *p, const struct demq_param *def,
                             const char *label, const char *text, char *err, size_t n_err)
{
    int rc;
    switch (def->kind) {
    case DEMQ_PARAM_REAL: {
        double x;
        rc = demq_parse_real(text, &x);
        if (rc == -EINVAL) {
            snprintf(err, n_err, "%s expects a number, got '%s'", label, text);
            return rc;
        }
        if (rc)
            return out_of_range(def, label, text, err, n_err);
        rc = set_real(p, def, label, x, err, n_err);
        break;
    }
    case DEMQ_PARAM_COUNT: {
        uint64_t v;
        if (demq_parse_u64(text, &v)) {
            snprintf(err, n_err, "%s expects a non-negative integer, got '%s'", label, text);
            return -EINVAL;
        }
        rc = set_count(p, def, label, v, err, n_err);
        break;
    }
    case DEMQ_PARAM_CYCLES:
        rc = set_cycles(p, label, text, err, n_err);
        break;
    case DEMQ_PARAM_PATH:
        rc = set_path(p, label, text, strlen(text), err, n_err);
        break;
    default:
        return -EINVAL;
    }
    if (!rc)
        p->given |= 1u << id_of(def);
    return rc;
}

static int given(const struct demq_job_params *p, enum demq_param_id id)
{
    return (p->given >> id) & 1u;
}

uint64_t demq_job_params_cycles(const struct demq_job_params *p, int *is_capped)
{
    if (is_capped)
        *is_capped = 0;
    if (p->cycles)
        return p->cycles;
    double c = ceil(p->strain / (4.0 * p->gamma) - 1e-9);
    if (c > DEMQ_CYCLES_MAX) {
        if (is_capped)
            *is_capped = 1;
        c = DEMQ_CYCLES_MAX;
    }
    return c < 1.0 ? 1 : (uint64_t)c;
}

uint64_t demq_shear_quarter_steps(double gamma, double inertial, double pressure, double dt)
{
    double nq = round(gamma / (inertial * sqrt(pressure) * dt));
    if (nq < 1.0)
        nq = 1.0;
    return nq > 1e15 ? 0 : (uint64_t)nq;
}

double demq_job_params_steps(const struct demq_job_params *p, double dt)
{
    const uint64_t nq = demq_shear_quarter_steps(p->gamma, p->inertial_number, p->pressure, dt);
    return 4.0 * (double)nq * (double)demq_job_params_cycles(p, NULL);
}

int demq_job_params_check(const struct demq_job_params *p, int is_cli, char *err, size_t n_err)
{
    for (size_t i = 0; i < DEMQ_P_COUNT; i++) {
        const struct demq_param *def = &demq_param_table[i];
        if ((def->flags & DEMQ_PARAM_REQUIRED) && !given(p, (enum demq_param_id)i)) {
            if (is_cli)
                snprintf(err, n_err, "%s is required", def->option);
            else
                snprintf(err, n_err, "'mu', 'gamma' and 'seed' are required");
            return -EINVAL;
        }
    }
    if (p->cycles && given(p, DEMQ_P_STRAIN)) {
        snprintf(err, n_err,
                 is_cli ? "give --cycles or --strain, not both"
                        : "give 'cycles' or 'strain', not both");
        return -EINVAL;
    }
    const uint64_t cycles = demq_job_params_cycles(p, NULL);
    for (size_t k = 0; k < p->n_hires; k++)
        if (p->hires[k] >= cycles) {
            snprintf(err, n_err, "hires cycle %llu is not in the run (cycles 0 to %llu)",
                     (unsigned long long)p->hires[k], (unsigned long long)cycles - 1);
            return -EINVAL;
        }
    return 0;
}

/* Every real goes in as a JSON real (1 and 1.0 are the same point) and jansson prints it with
 * 17 significant digits, which reads back to the same double. */
char *demq_job_params_canonical(const struct demq_job_params *p, const char *engine_version)
{
    json_t *o =
        json_pack("{s:s, s:f, s:f, s:I, s:I, s:f, s:f}", "engine_version", engine_version, "mu",
                  p->mu, "gamma", p->gamma, "seed", (json_int_t)p->seed, "n", (json_int_t)p->n,
                  "pressure", p->pressure, "inertial_number", p->inertial_number);
    if (!o)
        return NULL;
    int rc = 0;
    if (p->cycles)
        rc |= json_object_set_new(o, "cycles", json_integer((json_int_t)p->cycles));
    else
        rc |= json_object_set_new(o, "strain", json_real(p->strain));
    rc |= json_object_set_new(o, "hires_cycles",
                              p->hires_text ? json_string(p->hires_text) : json_null());
    rc |= json_object_set_new(o, "packing", p->packing ? json_string(p->packing) : json_null());
    char *s = rc ? NULL : json_dumps(o, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    json_decref(o);
    return s;
}

void demq_job_params_key(const char *canonical, char key[DEMQ_KEY_LEN + 1])
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (const unsigned char *c = (const unsigned char *)canonical; *c; c++) {
        h ^= *c;
        h *= 0x100000001b3ull;
    }
    snprintf(key, DEMQ_KEY_LEN + 1, "%016llx", (unsigned long long)h);
}

json_t *demq_job_params_file(const struct demq_job_params *p, const char *engine_version)
{
    json_t *h = json_array();
    for (size_t k = 0; h && k < p->n_hires; k++)
        json_array_append_new(h, json_integer((json_int_t)p->hires[k]));
    json_t *o =
        json_pack("{s:s, s:i, s:s, s:f, s:f, s:I, s:I, s:f, s:f, s:I, s:o, s:f, s:f, s:o, s:I}",
                  "format", "demq-job", "format_version", 1, "engine_version", engine_version, "mu",
                  p->mu, "gamma", p->gamma, "seed", (json_int_t)p->seed, "n", (json_int_t)p->n,
                  "pressure", p->pressure, "inertial_number", p->inertial_number, "cycles",
                  (json_int_t)demq_job_params_cycles(p, NULL), "hires_cycles", h, "barostat_time",
                  p->barostat_time, "skin", p->skin, "packing",
                  p->packing ? json_string(p->packing) : json_null(), "segment_frames",
                  (json_int_t)p->segment_frames);
    /* a length given as a strain (or the default strain) stays recorded as one: a resume that
     * is told --strain again then agrees with the job */
    const int from_strain = p->cycles == 0 || p->has_strain;
    if (o && from_strain && json_object_set_new(o, "strain", json_real(p->strain))) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static int file_field(struct demq_job_params *p, json_t *file, enum demq_param_id id, char *err,
                      size_t n_err)
{
    const struct demq_param *def = &demq_param_table[id];
    json_t *v = json_object_get(file, def->name);
    if (def->kind == DEMQ_PARAM_REAL) {
        if (!json_is_number(v)) {
            snprintf(err, n_err, "has no number '%s'", def->name);
            return -EINVAL;
        }
        *real_field(p, id) = json_number_value(v);
    } else {
        if (!json_is_integer(v) || json_integer_value(v) < 0) {
            snprintf(err, n_err, "has no count '%s'", def->name);
            return -EINVAL;
        }
        *count_field(p, id) = (uint64_t)json_integer_value(v);
    }
    return 0;
}

static int file_hires(struct demq_job_params *p, json_t *h, char *err, size_t n_err)
{
    size_t n = json_is_array(h) ? json_array_size(h) : 0;
    p->hires = malloc((n + 1) * sizeof *p->hires);
    if (!p->hires)
        return -ENOMEM;
    for (size_t k = 0; k < n; k++) {
        json_t *v = json_array_get(h, k);
        if (!json_is_integer(v) || json_integer_value(v) < 0 ||
            (k && (uint64_t)json_integer_value(v) <= p->hires[k - 1])) {
            snprintf(err, n_err, "'hires_cycles' is not an ascending list of cycles");
            return -EINVAL;
        }
        p->hires[k] = (uint64_t)json_integer_value(v);
    }
    p->n_hires = n;
    return 0;
}

int demq_job_params_from_file(struct demq_job_params *p, json_t *file, char *err, size_t n_err)
{
    static const enum demq_param_id fields[] = {
        DEMQ_P_MU,       DEMQ_P_GAMMA,  DEMQ_P_SEED,          DEMQ_P_N,    DEMQ_P_PRESSURE,
        DEMQ_P_INERTIAL, DEMQ_P_CYCLES, DEMQ_P_BAROSTAT_TIME, DEMQ_P_SKIN, DEMQ_P_SEGMENT_FRAMES};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        int rc = file_field(p, file, fields[i], err, n_err);
        if (rc)
            return rc;
    }
    json_t *st = json_object_get(file, "strain");
    p->has_strain = json_is_number(st);
    if (p->has_strain)
        p->strain = json_number_value(st);
    json_t *pk = json_object_get(file, "packing");
    if (json_is_string(pk) && dup_string(&p->packing, json_string_value(pk)))
        return -ENOMEM;
    return file_hires(p, json_object_get(file, "hires_cycles"), err, n_err);
}

static int same_list(const struct demq_job_params *a, const struct demq_job_params *b)
{
    if (a->n_hires != b->n_hires)
        return 0;
    for (size_t k = 0; k < a->n_hires; k++)
        if (a->hires[k] != b->hires[k])
            return 0;
    return 1;
}

static int conflict_value(const struct demq_job_params *file, const struct demq_job_params *cli,
                          enum demq_param_id id, char *err, size_t n_err)
{
    const struct demq_param *def = &demq_param_table[id];
    struct demq_job_params *f = (struct demq_job_params *)file, *c = (struct demq_job_params *)cli;
    if (def->kind == DEMQ_PARAM_REAL) {
        if (id == DEMQ_P_STRAIN && !file->has_strain)
            goto differ;
        if (*real_field(f, id) == *real_field(c, id))
            return 0;
        snprintf(err, n_err, "%s %.17g conflicts with the job's %s = %.17g", def->option,
                 *real_field(c, id), def->name, *real_field(f, id));
        return -EINVAL;
    }
    if (def->kind == DEMQ_PARAM_COUNT) {
        if (*count_field(f, id) == *count_field(c, id))
            return 0;
        snprintf(err, n_err, "%s %llu conflicts with the job's %s = %llu", def->option,
                 (unsigned long long)*count_field(c, id), def->name,
                 (unsigned long long)*count_field(f, id));
        return -EINVAL;
    }
    if (def->kind == DEMQ_PARAM_CYCLES
            ? same_list(file, cli)
            : !strcmp(file->packing ? file->packing : "", cli->packing ? cli->packing : ""))
        return 0;
differ:
    snprintf(err, n_err, "%s conflicts with the job", def->option);
    return -EINVAL;
}

int demq_job_params_conflict(const struct demq_job_params *file, const struct demq_job_params *cli,
                             char *err, size_t n_err)
{
    for (size_t i = 0; i < DEMQ_P_COUNT; i++)
        if (given(cli, (enum demq_param_id)i)) {
            int rc = conflict_value(file, cli, (enum demq_param_id)i, err, n_err);
            if (rc)
                return rc;
        }
    return 0;
}
