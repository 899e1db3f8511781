/* cli.h - what the subcommands of demq-engine share: one option-table parser, the strict
 * number parsers (the contract's, with the command line's messages), exit codes, reading a
 * configuration and JSON output. Private to the command-line program; the library never sees
 * it. */
#ifndef DEMQ_ENGINE_CLI_H
#define DEMQ_ENGINE_CLI_H

#include <jansson.h>
#include <stdint.h>
#include <sysexits.h>

#include "contract.h"
#include "dem.h"

/* Exit codes: the contract's DEMQ_EXIT_* (sysexits values): 0 done, 64 bad command line, 65
 * bad input data or parameters, 66 input file missing, 73 output not written, 70 internal
 * error; run: 75 checkpointed, 1 internal or I/O error. EX_IOERR (74) when stdout fails. */

/* One option of a command's table: --name VALUE or --name=VALUE (a unique prefix of the name
 * will do, as with getopt_long). A table ends with a NULL name; --help and -h are implied. */
enum dem_cli_kind {
    DEM_CLI_STRING,  /* const char **value: the text */
    DEM_CLI_REAL,    /* double *value: a finite number */
    DEM_CLI_COUNT,   /* uint64_t *value: a non-negative integer */
    DEM_CLI_THREADS, /* int *value: 1 to 256 (no result depends on it) */
    DEM_CLI_CALL,    /* set(opt, text): the command's own parser */
};
struct dem_cli_opt {
    const char *name; /* without the dashes: "mu" */
    enum dem_cli_kind kind;
    void *value;
    int *is_given; /* set to 1 when the option is given (may be NULL) */
    /* DEM_CLI_CALL: 0, or the exit status after a message */
    int (*set)(const struct dem_cli_opt *opt, const char *text);
    const void *ctx; /* for set */
};
#define DEM_CLI_HELP (-1) /* dem_cli_parse printed the usage: exit 0 */

/* Parses argv[1..argc-1] (argv[0] is the command) against the table. Positional arguments are
 * moved, in order, to argv[1..*n_pos]; with n_pos NULL there must be none. Returns 0,
 * DEM_CLI_HELP (usage printed on stdout) or an exit status after a message on stderr
 * ("demq-engine CMD: ..."). */
int dem_cli_parse(const char *cmd, const char *usage, int argc, char **argv,
                  const struct dem_cli_opt *opts, int *n_pos);

/* The one strict number parser of the command line (the contract's demq_parse_real and
 * demq_parse_u64): 0, or EX_USAGE after "demq-engine: --opt expects a finite number, got
 * 'text'" (a real must be finite: NaN and infinities are refused). */
int dem_cli_parse_double(const char *opt, const char *text, double *out);
int dem_cli_parse_u64(const char *opt, const char *text, uint64_t *out);
/* --threads N, 1 to 256 (the results do not depend on it) */
int dem_cli_parse_threads(const char *text, int *out);
/* "demq-engine CMD: " and the message on stderr; returns status (for `return dem_cli_fail(..)`) */
int dem_cli_fail(int status, const char *cmd, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Checks, before a long computation, that path can be written: a regular file (or none) in a
 * directory that exists and is writable, or a character device or FIFO (written in place); a
 * directory, block device or socket is refused. 0 or EX_CANTCREAT with a message. */
int dem_cli_check_writable(const char *cmd, const char *path);
/* Reads a packing file (HDF5, with its contact history) or a LAMMPS data file into s (not
 * set up): 0, or EX_NOINPUT / EX_DATAERR after a message naming the file. */
int dem_cli_read_configuration(const char *cmd, const char *path, struct dem_system *s,
                               struct dem_history *hist);
/* Prints the object as one line on stdout and frees it; returns 0 or EX_SOFTWARE. */
int dem_cli_print_json(json_t *obj);
int dem_cli_exit_for(int dem_code);
double dem_cli_now_s(void); /* dem_clock_wall_s() */

int dem_cmd_integrate(int argc, char **argv);
int dem_cmd_bench(int argc, char **argv);
int dem_cmd_jam(int argc, char **argv);
int dem_cmd_run(int argc, char **argv);
int dem_cmd_analyze(int argc, char **argv);
int dem_cmd_sweep(int argc, char **argv);

#endif
