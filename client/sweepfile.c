/* sweepfile.c - demq sweep --file F: a sweep described in a JSON file (campaigns/README.md):
 * {"name": "repro", "mu": [0, 0.1], "gamma": [0.01, 0.02], "seeds": "1-4", "n": 2000, ...}.
 * The file becomes the same text the command line would give, so the contract checks a file's
 * values exactly as it checks options (jobs.c); what the command line gives wins. Nothing here
 * knows a parameter's range or talks to the daemon. */
#include "demq.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *const list_keys[3] = {"mu", "gamma", "seeds"};

static const char *keep(struct demq_sweep_spec *s, char *str)
{
    if (!str || s->n_owned == (int)(sizeof s->owned / sizeof s->owned[0])) {
        free(str);
        return NULL;
    }
    s->owned[s->n_owned++] = str;
    return str;
}

void demq_sweep_spec_release(struct demq_sweep_spec *s)
{
    for (int i = 0; i < s->n_owned; i++)
        free(s->owned[i]);
    s->n_owned = 0;
}

/* "FILE: KEY: MESSAGE" as a usage error */
__attribute__((format(printf, 4, 5))) static int bad_key(struct demq_ctx *ctx, const char *path,
                                                         const char *key, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return demq_usage_error(ctx, "--file '%s': key '%s': %s", path, key, msg);
}

/* a number or a string as the command line's text (a real with 17 digits, which reads back to
 * the same double); NULL for any other JSON value */
static char *value_text(json_t *v)
{
    char buf[64];
    if (json_is_string(v))
        return strdup(json_string_value(v));
    if (json_is_integer(v))
        snprintf(buf, sizeof buf, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        snprintf(buf, sizeof buf, "%.17g", json_real_value(v));
    else
        return NULL;
    return strdup(buf);
}

/* a list: "0,0.1" / "1-4" as the command line takes it, or an array of numbers (or strings),
 * joined with commas; NULL for anything else, an empty array included */
static char *list_text(json_t *v)
{
    if (json_is_string(v))
        return strdup(json_string_value(v));
    if (!json_is_array(v) || !json_array_size(v))
        return NULL;
    size_t cap = 32 * json_array_size(v) + 1, len = 0, i;
    char *out = calloc(1, cap);
    json_t *x;
    json_array_foreach(v, i, x)
    {
        char *t = value_text(x);
        if (!out || !t || strchr(t, ',') || len + strlen(t) + 2 > cap) {
            free(t);
            free(out);
            return NULL;
        }
        len += (size_t)snprintf(out + len, cap - len, "%s%s", i ? "," : "", t);
        free(t);
    }
    return out;
}

/* "FILE: KEY" for the contract's messages */
static const char *label_of(struct demq_sweep_spec *s, const char *path, const char *key)
{
    size_t n = strlen(path) + strlen(key) + 12;
    char *l = malloc(n);
    if (l)
        snprintf(l, n, "%s: %s", path, key);
    return keep(s, l);
}

static int known_keys(char *out, size_t cap)
{
    int len = snprintf(out, cap, "name, comment, mu, gamma, seeds, priority");
    for (int id = 0; id < DEMQ_P_COUNT; id++) {
        const struct demq_param *def = &demq_param_table[id];
        if ((def->flags & DEMQ_PARAM_API) && !(def->flags & DEMQ_PARAM_REQUIRED) && len < (int)cap)
            len += snprintf(out + len, cap - (size_t)len, ", %s", def->name);
    }
    return 0;
}

static int job_key(struct demq_ctx *ctx, const char *path, struct demq_sweep_spec *s,
                   const char *key, json_t *v)
{
    const struct demq_param *def = demq_param_by_name(key);
    if (!def || !(def->flags & DEMQ_PARAM_API) || (def->flags & DEMQ_PARAM_REQUIRED)) {
        char keys[512];
        known_keys(keys, sizeof keys);
        return bad_key(ctx, path, key, "not a key of a sweep file (%s)", keys);
    }
    const int id = (int)(def - demq_param_table);
    if (s->jo.text[id])
        return 0; /* the command line's */
    char *t = value_text(v);
    if (!t)
        return bad_key(ctx, path, key, "expected a number or a string");
    if (!(s->jo.text[id] = keep(s, t)) || !(s->jo.label[id] = label_of(s, path, key)))
        return DEMQ_RC_FAILED;
    return 0;
}

static int list_key(struct demq_ctx *ctx, const char *path, struct demq_sweep_spec *s, int k,
                    json_t *v)
{
    if (s->lists[k])
        return 0;
    char *t = list_text(v);
    if (!t)
        return bad_key(ctx, path, list_keys[k],
                       "expected a non-empty array of numbers or a string such as \"%s\"",
                       k == 2 ? "1-4" : "0,0.1");
    if (!(s->lists[k] = keep(s, t)) || !(s->list_label[k] = label_of(s, path, list_keys[k])))
        return DEMQ_RC_FAILED;
    return 0;
}

static int one_key(struct demq_ctx *ctx, const char *path, struct demq_sweep_spec *s,
                   const char *key, json_t *v)
{
    for (int k = 0; k < 3; k++)
        if (!strcmp(key, list_keys[k]))
            return list_key(ctx, path, s, k, v);
    if (!strcmp(key, "comment"))
        return json_is_string(v) ? 0 : bad_key(ctx, path, key, "expected a string");
    if (!strcmp(key, "name")) {
        if (!json_is_string(v))
            return bad_key(ctx, path, key, "expected a string");
        if (!s->name) {
            s->name = keep(s, strdup(json_string_value(v)));
            s->name_label = label_of(s, path, key);
        }
        return s->name && s->name_label ? 0 : DEMQ_RC_FAILED;
    }
    if (!strcmp(key, "priority")) {
        if (!json_is_integer(v))
            return bad_key(ctx, path, key, "expected an integer");
        if (!s->jo.priority)
            s->jo.priority = keep(s, value_text(v));
        return s->jo.priority ? 0 : DEMQ_RC_FAILED;
    }
    return job_key(ctx, path, s, key, v);
}

int demq_sweep_file_load(struct demq_ctx *ctx, const char *path, struct demq_sweep_spec *s)
{
    json_error_t e;
    if (access(path, R_OK))
        return demq_usage_error(ctx, "--file: cannot read '%s': %s", path, strerror(errno));
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &e);
    if (!root)
        return demq_usage_error(ctx, "--file '%s': not JSON: line %d: %s", path, e.line, e.text);
    int rc = 0;
    if (!json_is_object(root))
        rc = demq_usage_error(ctx, "--file '%s': not a JSON object", path);
    const char *key;
    json_t *v;
    json_object_foreach(root, key, v)
    {
        if (rc)
            break;
        rc = one_key(ctx, path, s, key, v);
    }
    json_decref(root);
    if (!rc && s->jo.label[DEMQ_P_CYCLES] && s->jo.label[DEMQ_P_STRAIN])
        rc = bad_key(ctx, path, "cycles", "give cycles or strain, not both");
    if (rc == DEMQ_RC_FAILED)
        fprintf(stderr, "demq: out of memory\n");
    return rc;
}
