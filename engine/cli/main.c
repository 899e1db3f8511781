/* main.c - demq-engine, the command line of the engine: the table of subcommands. Each
 * subcommand lives in its own cmd_*.c; what they share is in cli.c. Nothing here talks to the
 * daemon. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "dem.h"

struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
};

static const struct command commands[] = {
    {"integrate", dem_cmd_integrate, "plain DEM steps on a packing or LAMMPS data file"},
    {"jam", dem_cmd_jam, "a jammed packing by quasi-static compression"},
    {"bench", dem_cmd_bench, "time the force + integrate loop"},
    {"run", dem_cmd_run, "a whole cyclic-shear job in a job directory"},
    {"analyze", dem_cmd_analyze, "the observables of a job's trajectory (analysis.h5)"},
    {"analyze-sweep", dem_cmd_sweep, "phi_f and the state diagram over analysed jobs"},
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
        return DEMQ_EXIT_USAGE;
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
    return DEMQ_EXIT_USAGE;
}
