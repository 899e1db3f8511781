/* params.c - validation, canonical form and key of a job's parameter set. The canonical form is
 * the identity of a job: two submissions with the same canonical text are the same job. It does
 * not decide anything about the queue or talk to the engine. */
#include "params.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

void demq_params_init(struct demq_params *p, const char *engine_version)
{
    memset(p, 0, sizeof *p);
    p->mu = NAN;
    p->gamma = NAN;
    p->seed = UINT64_MAX; /* required: "not given" */
    p->n = 5000;
    p->pressure = 4e-3;
    p->inertial_number = 2e-4;
    p->strain = DEMQ_DEFAULT_STRAIN;
    snprintf(p->engine_version, sizeof p->engine_version, "%s", engine_version);
}

static int get_real(json_t *v, const char *name, double *out, char *err, size_t n_err)
{
    if (!json_is_number(v)) {
        snprintf(err, n_err, "'%s' must be a number", name);
        return -EINVAL;
    }
    *out = json_number_value(v);
    if (!isfinite(*out)) {
        snprintf(err, n_err, "'%s' must be finite", name);
        return -EINVAL;
    }
    return 0;
}

static int get_uint(json_t *v, const char *name, uint64_t lo, uint64_t hi, uint64_t *out, char *err,
                    size_t n_err)
{
    if (!json_is_integer(v) || json_integer_value(v) < 0 || (uint64_t)json_integer_value(v) < lo ||
        (uint64_t)json_integer_value(v) > hi) {
        snprintf(err, n_err, "'%s' must be an integer in [%llu, %llu]", name,
                 (unsigned long long)lo, (unsigned long long)hi);
        return -EINVAL;
    }
    *out = (uint64_t)json_integer_value(v);
    return 0;
}

static int set_real_field(struct demq_params *p, const char *name, json_t *v, char *err,
                          size_t n_err)
{
    double x;
    int rc = get_real(v, name, &x, err, n_err);
    if (rc)
        return rc;
    if (!strcmp(name, "mu")) {
        if (x < 0.0)
            goto range;
        p->mu = x;
    } else if (!strcmp(name, "gamma")) {
        if (!(x > 0.0 && x <= 1.0)) {
            snprintf(err, n_err, "'gamma' must be in (0, 1], got %g", x);
            return -EINVAL;
        }
        p->gamma = x;
    } else if (!strcmp(name, "pressure")) {
        if (!(x > 0.0))
            goto range;
        p->pressure = x;
    } else if (!strcmp(name, "inertial_number")) {
        if (!(x > 0.0 && x <= 1.0)) {
            snprintf(err, n_err, "'inertial_number' must be in (0, 1], got %g", x);
            return -EINVAL;
        }
        p->inertial_number = x;
    } else { /* strain */
        if (!(x > 0.0))
            goto range;
        p->strain = x;
        p->has_strain = 1;
    }
    return 0;
range:
    snprintf(err, n_err, "'%s' must be %s, got %g", name, strcmp(name, "mu") ? "> 0" : ">= 0", x);
    return -EINVAL;
}

static int set_string_field(struct demq_params *p, const char *name, json_t *v, char *err,
                            size_t n_err)
{
    const char *s = json_string_value(v);
    if (!s) {
        snprintf(err, n_err, "'%s' must be a string", name);
        return -EINVAL;
    }
    size_t len = strlen(s);
    if (!strcmp(name, "hires_cycles")) {
        if (len == 0 || len >= sizeof p->hires_cycles || strspn(s, "0123456789,-") != len) {
            snprintf(err, n_err, "'hires_cycles' must be a list like \"10,100-102\"");
            return -EINVAL;
        }
        memcpy(p->hires_cycles, s, len + 1);
        return 0;
    }
    if (s[0] != '/' || len >= sizeof p->packing || len != json_string_length(v)) {
        snprintf(err, n_err, "'packing' must be an absolute path");
        return -EINVAL;
    }
    memcpy(p->packing, s, len + 1);
    return 0;
}

int demq_params_set(struct demq_params *p, const char *name, json_t *v, char *err, size_t n_err)
{
    static const char *const reals[] = {"mu", "gamma", "pressure", "inertial_number", "strain"};
    for (size_t i = 0; i < sizeof reals / sizeof reals[0]; i++)
        if (!strcmp(name, reals[i]))
            return set_real_field(p, name, v, err, n_err);
    if (!strcmp(name, "seed"))
        return get_uint(v, "seed", 0, INT64_MAX, &p->seed, err, n_err);
    if (!strcmp(name, "n"))
        return get_uint(v, "n", DEMQ_N_MIN, DEMQ_N_MAX, &p->n, err, n_err);
    if (!strcmp(name, "cycles"))
        return get_uint(v, "cycles", 1, DEMQ_CYCLES_MAX, &p->cycles, err, n_err);
    if (!strcmp(name, "hires_cycles") || !strcmp(name, "packing"))
        return set_string_field(p, name, v, err, n_err);
    return -ENOENT;
}

int demq_params_check(const struct demq_params *p, char *err, size_t n_err)
{
    if (isnan(p->mu) || isnan(p->gamma) || p->seed == UINT64_MAX) {
        snprintf(err, n_err, "'mu', 'gamma' and 'seed' are required");
        return -EINVAL;
    }
    if (p->cycles && p->has_strain) {
        snprintf(err, n_err, "give 'cycles' or 'strain', not both");
        return -EINVAL;
    }
    return 0;
}

/* Every real goes in as a JSON real (1 and 1.0 are the same point) and jansson prints it with
 * 17 significant digits, which reads back to the same double. */
char *demq_params_canonical(const struct demq_params *p)
{
    json_t *o =
        json_pack("{s:s, s:f, s:f, s:I, s:I, s:f, s:f}", "engine_version", p->engine_version, "mu",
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
                              p->hires_cycles[0] ? json_string(p->hires_cycles) : json_null());
    rc |= json_object_set_new(o, "packing", p->packing[0] ? json_string(p->packing) : json_null());
    char *s = rc ? NULL : json_dumps(o, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    json_decref(o);
    return s;
}

void demq_params_key(const char *canonical, char key[DEMQ_KEY_LEN + 1])
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (const unsigned char *c = (const unsigned char *)canonical; *c; c++) {
        h ^= *c;
        h *= 0x100000001b3ull;
    }
    snprintf(key, DEMQ_KEY_LEN + 1, "%016llx", (unsigned long long)h);
}

int demq_is_valid_name(const char *s)
{
    size_t len = strlen(s);
    return len > 0 && len <= 100 &&
           strspn(s, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") == len;
}
