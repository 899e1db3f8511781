/* options.c - command lines: the one option parser of every command (long options only,
 * anywhere on the line, as git's parse-options), usage errors, strict numbers, and the job
 * options, validated by the contract (schema/contract) exactly as demqd validates them. It
 * never talks to the daemon. */
#include "demq.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int demq_usage_error(const struct demq_ctx *ctx, const char *fmt, ...)
{
    const char *name = ctx->cmd ? ctx->cmd->name : "", *sp = *name ? " " : "";
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "demq%s%s: ", sp, name);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "; see 'demq %s%s--help'\n", name, sp);
    va_end(ap);
    return DEMQ_RC_USAGE;
}

/* The optimal string alignment distance of a and b (edits, with swaps of neighbours), for
 * "did you mean": names are short, so the three rows fit on the stack. */
static size_t edit_distance(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    if (na > 63 || nb > 63)
        return (size_t)-1;
    size_t rows[3][64], *prev2 = rows[0], *prev = rows[1], *cur = rows[2];
    for (size_t j = 0; j <= nb; j++)
        prev[j] = j;
    for (size_t i = 1; i <= na; i++) {
        cur[0] = i;
        for (size_t j = 1; j <= nb; j++) {
            size_t cost = a[i - 1] != b[j - 1], d = prev[j - 1] + cost;
            if (prev[j] + 1 < d)
                d = prev[j] + 1;
            if (cur[j - 1] + 1 < d)
                d = cur[j - 1] + 1;
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] &&
                prev2[j - 2] + 1 < d)
                d = prev2[j - 2] + 1;
            cur[j] = d;
        }
        size_t *t = prev2;
        prev2 = prev;
        prev = cur;
        cur = t;
    }
    return prev[nb];
}

const char *demq_suggest(const char *typed, const char *const *names, size_t n)
{
    const char *best = NULL;
    size_t best_d = (size_t)-1, len = strlen(typed);
    for (size_t i = 0; i < n; i++) {
        size_t d = edit_distance(typed, names[i]);
        if (len >= 2 && !strncmp(names[i], typed, len))
            d = 1; /* a prefix: "sub" for submit */
        if (d < best_d) {
            best_d = d;
            best = names[i];
        }
    }
    return best_d <= 2 && best_d < len ? best : NULL;
}

/* the entry of opts (or of the common options) for "--name": *job_id is set for DEMQ_OPT_JOB */
static const struct demq_opt *find_opt(const struct demq_opt *opts, const struct demq_opt *common,
                                       const char *name, enum demq_param_id *job_id)
{
    for (const struct demq_opt *t = opts; t && t->name; t++) {
        if (t->kind != DEMQ_OPT_JOB && !strcmp(t->name, name))
            return t;
        if (t->kind == DEMQ_OPT_JOB) {
            char option[80];
            snprintf(option, sizeof option, "--%s", name);
            const struct demq_param *def = demq_param_by_option(option);
            if (def && (def->flags & DEMQ_PARAM_API) && !(def->flags & DEMQ_PARAM_REQUIRED)) {
                *job_id = (enum demq_param_id)(def - demq_param_table);
                return t;
            }
        }
    }
    for (const struct demq_opt *t = common; t->name; t++)
        if (!strcmp(t->name, name))
            return t;
    return NULL;
}

/* "unknown option '--stat' (did you mean '--state'?)" */
static int unknown_opt(const struct demq_ctx *ctx, const struct demq_opt *opts,
                       const struct demq_opt *common, const char *name)
{
    const char *names[64];
    size_t n = 0;
    for (const struct demq_opt *t = opts; t && t->name && n < 48; t++)
        if (t->kind != DEMQ_OPT_JOB)
            names[n++] = t->name;
        else
            for (size_t i = 0; i < DEMQ_P_COUNT && n < 48; i++)
                if ((demq_param_table[i].flags & DEMQ_PARAM_API) &&
                    !(demq_param_table[i].flags & DEMQ_PARAM_REQUIRED))
                    names[n++] = demq_param_table[i].option + 2;
    for (const struct demq_opt *t = common; t->name; t++)
        names[n++] = t->name;
    const char *s = demq_suggest(name, names, n);
    if (s)
        return demq_usage_error(ctx, "unknown option '--%s' (did you mean '--%s'?)", name, s);
    return demq_usage_error(ctx, "unknown option '--%s'", name);
}

/* one option at argv[*i] (the text after "--" in a): its value stored, *i past it */
static int take_opt(struct demq_ctx *ctx, const struct demq_opt *o, enum demq_param_id job_id,
                    const char *name, const char *eq, int argc, char **argv, int *i)
{
    const char *val = eq ? eq + 1 : NULL;
    if (o->kind == DEMQ_OPT_FLAG) {
        if (eq)
            return demq_usage_error(ctx, "option '--%s' takes no value", name);
        *(int *)o->val = 1;
        return 0;
    }
    if (!val) {
        if (*i + 1 >= argc)
            return demq_usage_error(ctx, "option '--%s' needs a value", name);
        val = argv[++*i];
    }
    if (o->kind == DEMQ_OPT_STR)
        *(const char **)o->val = val;
    else
        ((struct demq_job_opts *)o->val)->text[job_id] = val;
    return 0;
}

/* the option at argv[*i] ("--name", "--name=value" or "--name value") */
static int one_opt(struct demq_ctx *ctx, const struct demq_opt *opts, const struct demq_opt *common,
                   int argc, char **argv, int *i)
{
    const char *a = argv[*i], *eq = strchr(a + 2, '=');
    char name[64];
    snprintf(name, sizeof name, "%.*s", eq ? (int)(eq - a - 2) : 63, a + 2);
    enum demq_param_id job_id = DEMQ_P_COUNT;
    const struct demq_opt *o = find_opt(opts, common, name, &job_id);
    if (!o)
        return unknown_opt(ctx, opts, common, name);
    return take_opt(ctx, o, job_id, name, eq, argc, argv, i);
}

static void describe_one(struct demq_ctx *ctx, const char *name, int has_value)
{
    if (ctx->n_desc < DEMQ_DESC_MAX)
        ctx->desc[ctx->n_desc++] = (struct demq_opt_desc){name, has_value};
}

/* the command's options, a job option for each optional API parameter of the contract */
static void describe(struct demq_ctx *ctx, const struct demq_opt *opts)
{
    ctx->n_desc = 0;
    for (const struct demq_opt *t = opts; t && t->name; t++) {
        if (t->kind != DEMQ_OPT_JOB) {
            describe_one(ctx, t->name, t->kind != DEMQ_OPT_FLAG);
            continue;
        }
        for (size_t i = 0; i < DEMQ_P_COUNT; i++)
            if ((demq_param_table[i].flags & DEMQ_PARAM_API) &&
                !(demq_param_table[i].flags & DEMQ_PARAM_REQUIRED))
                describe_one(ctx, demq_param_table[i].option + 2, 1);
    }
}

int demq_parse_opts(struct demq_ctx *ctx, int argc, char **argv, const struct demq_opt *opts,
                    int max_pos, char ***pos, int *n_pos)
{
    if (ctx->is_describe) {
        describe(ctx, opts);
        return DEMQ_RC_HELP;
    }
    const struct demq_opt common[] = {{"socket", DEMQ_OPT_STR, &ctx->socket_opt},
                                      {"state-dir", DEMQ_OPT_STR, &ctx->state_dir_opt},
                                      {"json", DEMQ_OPT_FLAG, &ctx->is_json},
                                      {"help", DEMQ_OPT_FLAG, &ctx->is_help},
                                      DEMQ_OPT_END};
    int n = 0, is_positional_only = 0;
    for (int i = 1; i < argc; i++) {
        char *a = argv[i];
        int rc;
        if (is_positional_only || strncmp(a, "--", 2) || !a[2]) {
            if (!strcmp(a, "--") && !is_positional_only)
                is_positional_only = 1;
            else
                argv[1 + n++] = a; /* i >= 1 + n: nothing unread is overwritten */
        } else if ((rc = one_opt(ctx, opts, common, argc, argv, &i))) {
            return rc;
        }
    }
    if (ctx->is_help) {
        printf("%s", ctx->cmd->help);
        return DEMQ_RC_HELP;
    }
    if (ctx->is_json && ctx->cmd->no_json)
        return demq_usage_error(ctx, "--json is not for 'demq %s' (%s)", ctx->cmd->name,
                                ctx->cmd->no_json);
    if (n > max_pos)
        return demq_usage_error(ctx, "unexpected argument '%s'", argv[1 + max_pos]);
    *pos = argv + 1;
    *n_pos = n;
    return demq_resolve_daemon(ctx);
}

int demq_opt_real(const struct demq_ctx *ctx, const char *option, const char *text, double *x)
{
    if (demq_parse_real(text, x))
        return demq_usage_error(ctx, "%s: '%s' is not a number", option, text);
    return 0;
}

/* an optional '-' and the contract's non-negative integer */
int demq_opt_int(const struct demq_ctx *ctx, const char *option, const char *text, long long *x)
{
    uint64_t v;
    const int is_negative = text[0] == '-';
    if (demq_parse_u64(text + is_negative, &v) || v > (uint64_t)LLONG_MAX)
        return demq_usage_error(ctx, "%s: '%s' is not an integer", option, text);
    *x = is_negative ? -(long long)v : (long long)v;
    return 0;
}

int demq_job_param_text(const struct demq_ctx *ctx, struct demq_job_params *p,
                        enum demq_param_id id, const char *label, const char *text)
{
    const struct demq_param *def = &demq_param_table[id];
    char err[512];
    int rc = demq_job_params_set_text(p, def, label, text, err, sizeof err);
    if (rc == -ENOMEM) {
        fprintf(stderr, "demq: out of memory\n");
        return DEMQ_RC_FAILED;
    }
    return rc ? demq_usage_error(ctx, "%s", err) : 0;
}

int demq_job_params_usable(const struct demq_ctx *ctx, const struct demq_job_params *p)
{
    char err[512];
    if (!demq_job_params_check(p, 1, err, sizeof err))
        return 0;
    return demq_usage_error(ctx, "%s", err);
}

int demq_opt_name(const struct demq_ctx *ctx, const char *option, const char *name)
{
    if (demq_is_valid_name(name))
        return 0;
    return demq_usage_error(ctx, "%s must be 1 to 100 characters of [A-Za-z0-9._-], not '%s'",
                            option, name);
}

int demq_opt_priority(const struct demq_ctx *ctx, const char *text, long long *x)
{
    if (demq_opt_int(ctx, "--priority", text, x))
        return DEMQ_RC_USAGE;
    if (*x < -DEMQ_PRIORITY_MAX || *x > DEMQ_PRIORITY_MAX)
        return demq_usage_error(ctx, "--priority must be an integer in [-1e9, 1e9], got %s", text);
    return 0;
}

json_t *demq_job_param_json(const struct demq_job_params *p, enum demq_param_id id)
{
    switch (id) {
    case DEMQ_P_MU:
        return json_real(p->mu);
    case DEMQ_P_GAMMA:
        return json_real(p->gamma);
    case DEMQ_P_SEED:
        return json_integer((json_int_t)p->seed);
    case DEMQ_P_N:
        return json_integer((json_int_t)p->n);
    case DEMQ_P_PRESSURE:
        return json_real(p->pressure);
    case DEMQ_P_INERTIAL:
        return json_real(p->inertial_number);
    case DEMQ_P_CYCLES:
        return json_integer((json_int_t)p->cycles);
    case DEMQ_P_STRAIN:
        return json_real(p->strain);
    case DEMQ_P_HIRES:
        return json_string(p->hires_text);
    case DEMQ_P_PACKING:
        return json_string(p->packing);
    default:
        return NULL; /* not an API field */
    }
}

/* demqd wants an absolute path (its workers run in the job directory); the file itself is
 * checked by demqd */
static int absolute_path(const char *path, char *out, size_t cap)
{
    char cwd[PATH_MAX];
    if (path[0] == '/' || !getcwd(cwd, sizeof cwd))
        return snprintf(out, cap, "%s", path) < (int)cap ? 0 : -ENAMETOOLONG;
    return demq_path_join(out, cap, cwd, path);
}

int demq_job_opts_apply(const struct demq_ctx *ctx, const struct demq_job_opts *o,
                        struct demq_job_params *p, json_t *req)
{
    for (int id = 0; id < DEMQ_P_COUNT; id++) {
        const struct demq_param *def = &demq_param_table[id];
        const char *text = o->text[id];
        char abs[PATH_MAX];
        if (!text)
            continue;
        if (id == DEMQ_P_PACKING) {
            if (absolute_path(text, abs, sizeof abs))
                return demq_usage_error(ctx, "--packing: the path '%s' is too long", text);
            text = abs;
        }
        const char *label = o->label[id] ? o->label[id] : def->option;
        int rc = demq_job_param_text(ctx, p, (enum demq_param_id)id, label, text);
        if (rc)
            return rc;
        json_object_set_new(req, def->name, demq_job_param_json(p, (enum demq_param_id)id));
    }
    long long prio = 0;
    if (o->priority) {
        if (demq_opt_priority(ctx, o->priority, &prio))
            return DEMQ_RC_USAGE;
        json_object_set_new(req, "priority", json_integer(prio));
    }
    return 0;
}
