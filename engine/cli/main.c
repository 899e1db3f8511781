/* main.c - demq-engine, the command line of the engine: a table of subcommands, shared option
 * helpers and the mapping of engine errors to exit codes. Each subcommand lives in its own
 * cmd_*.c. Nothing here talks to the daemon. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "dem.h"

int cli_parse_double(const char *opt, const char *text, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end || errno == ERANGE || !isfinite(v)) {
        fprintf(stderr, "demq-engine: %s expects a finite number, got '%s'\n", opt, text);
        return EX_USAGE;
    }
    *out = v;
    return 0;
}

int cli_parse_u64(const char *opt, const char *text, uint64_t *out)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(text, &end, 10);
    if (end == text || *end || errno == ERANGE || strchr(text, '-')) {
        fprintf(stderr, "demq-engine: %s expects a non-negative integer, got '%s'\n", opt, text);
        return EX_USAGE;
    }
    *out = v;
    return 0;
}

int cli_parse_threads(const char *text, int *out)
{
    uint64_t v;
    if (cli_parse_u64("--threads", text, &v))
        return EX_USAGE;
    if (v < 1 || v > 256) {
        fprintf(stderr, "demq-engine: --threads must be 1 to 256, got %s\n", text);
        return EX_USAGE;
    }
    *out = (int)v;
    return 0;
}

int cli_check_writable(const char *cmd, const char *path)
{
    char dir[4096];
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    if (access(dir, W_OK | X_OK) != 0) {
        fprintf(stderr, "demq-engine %s: cannot write '%s': directory '%s': %s\n", cmd, path, dir,
                strerror(errno));
        return EX_CANTCREAT;
    }
    return 0;
}

int cli_read_configuration(const char *cmd, const char *path, struct dem_system *s,
                           struct dem_history *hist)
{
    memset(hist, 0, sizeof *hist);
    int is_h5 = dem_file_is_hdf5(path);
    int err = DEM_OK;
    if (is_h5 < 0) {
        err = DEM_EIO;
        snprintf(s->errmsg, sizeof s->errmsg, "cannot open '%.400s': %s", path, strerror(errno));
    } else if (is_h5) {
        err = dem_packing_read(s, path, hist, NULL);
    } else {
        err = dem_lammps_read(s, path);
    }
    if (err) {
        fprintf(stderr, "demq-engine %s: %s\n", cmd, s->errmsg);
        return err == DEM_EIO ? EX_NOINPUT : EX_DATAERR;
    }
    return 0;
}

int cli_print_json(json_t *obj)
{
    if (!obj)
        return EX_SOFTWARE;
    char *text = json_dumps(obj, JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(obj);
    if (!text)
        return EX_SOFTWARE;
    puts(text);
    free(text);
    return fflush(stdout) ? EX_IOERR : 0;
}

double cli_now_s(void)
{
    return dem_wall_s();
}

int cli_exit_for(int dem_code)
{
    switch (dem_code) {
    case DEM_OK:
        return 0;
    case DEM_EFORMAT:
    case DEM_EINVAL:
        return EX_DATAERR;
    case DEM_EIO:
        return EX_IOERR;
    default:
        return EX_SOFTWARE;
    }
}

struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
};

static const struct command commands[] = {
    {"integrate", cmd_integrate, "plain DEM steps on a packing or LAMMPS data file"},
    {"jam", cmd_jam, "a jammed packing by quasi-static compression"},
    {"bench", cmd_bench, "time the force + integrate loop"},
    {"run", cmd_run, "a whole cyclic-shear job in a job directory"},
    {"analyze", cmd_analyze, "the observables of a job's trajectory (analysis.h5)"},
    {"analyze-sweep", cmd_analyze_sweep, "phi_f and the state diagram over analysed jobs"},
};

static void usage(FILE *fp)
{
    fprintf(fp, "usage: demq-engine <command> [options]\n\ncommands:\n");
    for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
        fprintf(fp, "  %-13s %s\n", commands[k].name, commands[k].summary);
    fprintf(fp, "\n'demq-engine <command> --help' describes a command.\n"
                "exit status: 0 done, 64 usage, 65 bad data or parameters, 66 missing input,\n"
                "73 output not written, 70 internal error.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return EX_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("demq-engine %s (%s)\n", DEM_VERSION, DEMQ_BUILD_FLAGS);
        return 0;
    }
    for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
        if (!strcmp(argv[1], commands[k].name))
            return commands[k].run(argc - 1, argv + 1);
    fprintf(stderr, "demq-engine: '%s' is not a command; see 'demq-engine --help'\n", argv[1]);
    return EX_USAGE;
}
