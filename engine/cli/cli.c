/* cli.c - what the subcommands of demq-engine share: the option-table parser (every command
 * states its options as a table, cli.h), the strict number parsers, reading a configuration
 * file of either kind, JSON output and the mapping of engine errors to exit codes. Nothing
 * here knows a particular command. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"

int dem_cli_fail(int status, const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "demq-engine %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return status;
}

int dem_cli_parse_double(const char *opt, const char *text, double *out)
{
    if (demq_parse_real(text, out)) {
        fprintf(stderr, "demq-engine: %s expects a finite number, got '%s'\n", opt, text);
        return DEMQ_EXIT_USAGE;
    }
    return 0;
}

int dem_cli_parse_u64(const char *opt, const char *text, uint64_t *out)
{
    if (demq_parse_u64(text, out)) {
        fprintf(stderr, "demq-engine: %s expects a non-negative integer, got '%s'\n", opt, text);
        return DEMQ_EXIT_USAGE;
    }
    return 0;
}

int dem_cli_parse_threads(const char *text, int *out)
{
    uint64_t v;
    if (dem_cli_parse_u64("--threads", text, &v))
        return DEMQ_EXIT_USAGE;
    if (v < 1 || v > 256) {
        fprintf(stderr, "demq-engine: --threads must be 1 to 256, got %s\n", text);
        return DEMQ_EXIT_USAGE;
    }
    *out = (int)v;
    return 0;
}

/* The entry for --name: an exact match, else the one option name starts with (getopt_long's
 * rule); NULL after a message if none or several. */
static const struct dem_cli_opt *find_opt(const char *cmd, const struct dem_cli_opt *opts,
                                          const char *name, size_t len)
{
    const struct dem_cli_opt *hit = NULL;
    int n_hits = 0;
    for (const struct dem_cli_opt *o = opts; o->name; o++) {
        if (strncmp(o->name, name, len))
            continue;
        if (strlen(o->name) == len)
            return o;
        hit = o;
        n_hits++;
    }
    if (n_hits == 1)
        return hit;
    dem_cli_fail(DEMQ_EXIT_USAGE, cmd, "%s option '--%.*s'; see 'demq-engine %s --help'",
                 n_hits ? "ambiguous" : "unknown", (int)len, name, cmd);
    return NULL;
}

/* Sets one option from its text: 0 or an exit status after a message. */
static int set_opt(const struct dem_cli_opt *o, const char *text)
{
    char opt[80];
    snprintf(opt, sizeof opt, "--%s", o->name);
    if (o->is_given)
        *o->is_given = 1;
    switch (o->kind) {
    case DEM_CLI_STRING:
        *(const char **)o->value = text;
        return 0;
    case DEM_CLI_REAL:
        return dem_cli_parse_double(opt, text, o->value);
    case DEM_CLI_COUNT:
        return dem_cli_parse_u64(opt, text, o->value);
    case DEM_CLI_THREADS:
        return dem_cli_parse_threads(text, o->value);
    case DEM_CLI_CALL:
        return o->set(o, text);
    }
    return DEMQ_EXIT_SOFTWARE;
}

int dem_cli_parse(const char *cmd, const char *usage, int argc, char **argv,
                  const struct dem_cli_opt *opts, int *n_pos)
{
    int n = 0, is_positional_only = 0;
    for (int i = 1; i < argc; i++) {
        char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            fputs(usage, stdout);
            return DEM_CLI_HELP;
        }
        if (!is_positional_only && !strcmp(a, "--")) {
            is_positional_only = 1;
        } else if (is_positional_only || strncmp(a, "--", 2) != 0) {
            if (!n_pos)
                return dem_cli_fail(DEMQ_EXIT_USAGE, cmd, "unexpected argument '%s'", a);
            argv[1 + n++] = a; /* never ahead of i: nothing unread is overwritten */
        } else {
            const char *eq = strchr(a + 2, '=');
            const struct dem_cli_opt *o =
                find_opt(cmd, opts, a + 2, eq ? (size_t)(eq - a - 2) : strlen(a + 2));
            if (!o)
                return DEMQ_EXIT_USAGE;
            if (!eq && i + 1 >= argc)
                return dem_cli_fail(DEMQ_EXIT_USAGE, cmd, "option '--%s' needs a value", o->name);
            int rc = set_opt(o, eq ? eq + 1 : argv[++i]);
            if (rc)
                return rc;
        }
    }
    if (n_pos)
        *n_pos = n;
    return 0;
}

int dem_cli_check_writable(const char *cmd, const char *path)
{
    char msg[512];
    const int kind = dem_file_output_kind(path, msg, sizeof msg);
    if (kind < 0)
        return dem_cli_fail(DEMQ_EXIT_CANTCREAT, cmd, "%s", msg);
    if (kind == DEM_FILE_STREAM) /* written in place: its directory is not written */
        return 0;
    const char *slash = strrchr(path, '/');
    char *dir = slash == path ? strdup("/")
                : slash       ? strndup(path, (size_t)(slash - path))
                              : strdup(".");
    if (!dir)
        return dem_cli_fail(DEMQ_EXIT_SOFTWARE, cmd, "out of memory");
    int rc = 0;
    if (access(dir, W_OK | X_OK) != 0)
        rc = dem_cli_fail(DEMQ_EXIT_CANTCREAT, cmd, "cannot write '%s': directory '%s': %s", path,
                          dir, strerror(errno));
    free(dir);
    return rc;
}

int dem_cli_read_configuration(const char *cmd, const char *path, struct dem_system *s,
                               struct dem_history *hist)
{
    int err = dem_packing_load(s, path, hist);
    if (err)
        return dem_cli_fail(err == DEM_EIO ? DEMQ_EXIT_NOINPUT : DEMQ_EXIT_DATAERR, cmd, "%s",
                            s->errmsg);
    return 0;
}

int dem_cli_print_json(json_t *obj)
{
    if (!obj) { /* json_pack fails on a NaN or an infinity, or out of memory */
        fprintf(stderr, "demq-engine: cannot make the JSON result (a value that is not finite, "
                        "or out of memory)\n");
        return DEMQ_EXIT_SOFTWARE;
    }
    char *text = json_dumps(obj, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(obj);
    if (!text)
        return DEMQ_EXIT_SOFTWARE;
    puts(text);
    free(text);
    return fflush(stdout) ? EX_IOERR : 0;
}

double dem_cli_now_s(void)
{
    return dem_clock_wall_s();
}

int dem_cli_exit_for(int dem_code)
{
    switch (dem_code) {
    case DEM_OK:
        return 0;
    case DEM_EFORMAT:
    case DEM_EINVAL:
        return DEMQ_EXIT_DATAERR;
    case DEM_EIO:
        return EX_IOERR;
    default:
        return DEMQ_EXIT_SOFTWARE;
    }
}
