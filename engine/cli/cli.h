/* cli.h - what the subcommands of demq-engine share: option parsing helpers, exit codes and
 * JSON output. Private to the command-line program; the library never sees it. */
#ifndef DEMQ_ENGINE_CLI_H
#define DEMQ_ENGINE_CLI_H

#include <jansson.h>

#include "dem.h"
#include <stdint.h>
#include <sysexits.h>

/* Exit codes (sysexits.h): 0 done, EX_USAGE 64 bad command line, EX_DATAERR 65 bad input
 * data or parameters, EX_NOINPUT 66 input file missing, EX_CANTCREAT 73 output not written,
 * EX_SOFTWARE 70 internal error. */

int cli_parse_double(const char *opt, const char *text, double *out);
int cli_parse_u64(const char *opt, const char *text, uint64_t *out);
/* --threads N, 1 to 256 (the results do not depend on it) */
int cli_parse_threads(const char *text, int *out);
/* Checks, before a long computation, that path's directory exists and is writable: 0 or
 * EX_CANTCREAT with a message. */
int cli_check_writable(const char *cmd, const char *path);
/* Reads a packing file (HDF5, with its contact history) or a LAMMPS data file into s (not
 * set up): 0, or EX_NOINPUT / EX_DATAERR after a message naming the file. */
int cli_read_configuration(const char *cmd, const char *path, struct dem_system *s,
                           struct dem_history *hist);
/* Prints the object as one line on stdout and frees it; returns 0 or EX_SOFTWARE. */
int cli_print_json(json_t *obj);
double cli_now_s(void);
int cli_exit_for(int dem_code);

int cmd_integrate(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_jam(int argc, char **argv);
int cmd_run(int argc, char **argv);
int cmd_analyze(int argc, char **argv);
int cmd_analyze_sweep(int argc, char **argv);

#endif
