/* demq.h - what the client's files share (internal to client/, not installed): the context of
 * one invocation, the option parser, the API calls, the job selection and the table printers.
 * Each command family lives in its own file (jobs.c, actions.c, watch.c, ...), as git's
 * builtin/ does; main.c holds the command table. */
#ifndef DEMQ_CLIENT_H
#define DEMQ_CLIENT_H

#include <curl/curl.h>
#include <jansson.h>
#include <limits.h>
#include <stdio.h>
#include <sys/types.h>

#include "contract.h"

/* Exit status of demq (not the engine's: contract.h has those). */
enum demq_rc {
    DEMQ_RC_HELP = -1, /* internal: help was printed, exit 0 */
    DEMQ_RC_OK = 0,
    DEMQ_RC_FAILED = 1,     /* a failure the daemon reported */
    DEMQ_RC_USAGE = 2,      /* a bad command line */
    DEMQ_RC_NO_DAEMON = 69, /* EX_UNAVAILABLE: no daemon answered */
};

struct demq_ctx;
struct demq_cmd {
    const char *name;
    int (*fn)(struct demq_ctx *ctx, int argc, char **argv);
    const char *summary;
    const char *help;
    const char *no_json; /* NULL if --json is honoured, else why it is refused */
};

/* An option as completion sees it (describe mode of demq_parse_opts). */
struct demq_opt_desc {
    const char *name;
    int has_value;
};
#define DEMQ_DESC_MAX 48

/* One invocation: the command, where the daemon is, the options every command takes. */
struct demq_ctx {
    const struct demq_cmd *cmd;
    const char *socket_opt, *state_dir_opt; /* --socket, --state-dir as given, or NULL */
    int is_json, is_help;
    int is_quiet_unreachable; /* an unreachable daemon is the caller's to report (watch) */
    /* describe mode: demq_parse_opts only lists the command's options here and returns
     * DEMQ_RC_HELP, before the command does anything (completion.c) */
    int is_describe, n_desc;
    struct demq_opt_desc desc[DEMQ_DESC_MAX];
    char socket[PATH_MAX], state_dir[PATH_MAX]; /* resolved by demq_parse_opts */
    char found_by[PATH_MAX + 64];               /* the rule that gave the socket */
    int has_own_socket;                         /* the socket is not state_dir/demqd.sock */
    CURL *curl;
};

/* ---- options.c: command lines ----------------------------------------------------------- */

enum demq_opt_kind {
    DEMQ_OPT_FLAG, /* val: int *, set to 1 */
    DEMQ_OPT_STR,  /* val: const char **, the text */
    DEMQ_OPT_JOB,  /* val: struct demq_job_opts *: any optional job parameter of the contract */
};
struct demq_opt {
    const char *name; /* without the dashes */
    enum demq_opt_kind kind;
    void *val;
};
#define DEMQ_OPT_END                                                                               \
    {                                                                                              \
        NULL, DEMQ_OPT_FLAG, NULL                                                                  \
    }

/* The text of each job option given, by contract parameter (demq_param_table's order). */
struct demq_job_opts {
    const char *text[DEMQ_P_COUNT];
    const char *label[DEMQ_P_COUNT]; /* how messages name a value; NULL: its option (--n) */
    const char *priority;
};

/* Prints "demq CMD: MESSAGE; see 'demq CMD --help'" and returns DEMQ_RC_USAGE. */
int demq_usage_error(const struct demq_ctx *ctx, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/* The options of opts plus --socket, --state-dir, --json and --help, anywhere on the line;
 * "--" ends them. The positional arguments are moved to argv[1 .. *n_pos] (in order) and
 * *pos points at them. Returns 0, DEMQ_RC_HELP (help printed) or DEMQ_RC_USAGE. More than
 * max_pos positional arguments is a usage error. */
int demq_parse_opts(struct demq_ctx *ctx, int argc, char **argv, const struct demq_opt *opts,
                    int max_pos, char ***pos, int *n_pos);
/* The name of names[0 .. n) closest to typed, if it is close enough to be a typo; else NULL. */
const char *demq_suggest(const char *typed, const char *const *names, size_t n);
/* Strict numbers of options (the contract's parsers): a usage error names the option. */
int demq_opt_real(const struct demq_ctx *ctx, const char *option, const char *text, double *x);
int demq_opt_int(const struct demq_ctx *ctx, const char *option, const char *text, long long *x);
/* A priority as demqd takes it: an integer, |p| <= 1e9. */
#define DEMQ_PRIORITY_MAX 1000000000LL
int demq_opt_priority(const struct demq_ctx *ctx, const char *text, long long *x);
/* --name or --sweep: a sweep's name as demqd takes it, or a usage error. */
int demq_opt_name(const struct demq_ctx *ctx, const char *option, const char *name);
/* The job options given, checked by the contract as demqd checks them, into p and as API
 * fields into req; a relative --packing becomes absolute. Returns 0 or an exit status. */
int demq_job_opts_apply(const struct demq_ctx *ctx, const struct demq_job_opts *o,
                        struct demq_job_params *p, json_t *req);
/* A job parameter's value from the command line (LABEL as typed: "--mu", "--seeds") into p. */
int demq_job_param_text(const struct demq_ctx *ctx, struct demq_job_params *p,
                        enum demq_param_id id, const char *label, const char *text);
/* After all parameters: the contract's checks across them (cycles or strain, hires cycles). */
int demq_job_params_usable(const struct demq_ctx *ctx, const struct demq_job_params *p);
/* The parameter's value in p as the API's JSON field (NULL for a field the API lacks). */
json_t *demq_job_param_json(const struct demq_job_params *p, enum demq_param_id id);
/* What a command returns after demq_parse_opts failed or printed help. */
static inline int demq_parsed(int rc)
{
    return rc == DEMQ_RC_HELP ? DEMQ_RC_OK : rc;
}

/* ---- where.c: where the daemon is ----------------------------------------------------- */

/* The socket and state directory from the options, the environment, the config file or the
 * per-user default (where.c says in which order), and the rule in found_by. 0 or an exit
 * status (a malformed config file is a usage error). */
int demq_resolve_daemon(struct demq_ctx *ctx);

/* ---- http.c: the daemon's API (schema/api.md) ------------------------------------------- */

/* METHOD PATH with BODY (may be NULL; stolen). On 2xx stores the reply object in *out and
 * returns 0; otherwise *out is NULL, one line is printed (unless is_quiet) and the return is
 * DEMQ_RC_FAILED (the daemon's error; *http_status says which) or DEMQ_RC_NO_DAEMON. */
int demq_api_ex(struct demq_ctx *ctx, const char *method, const char *path, json_t *body,
                json_t **out, long *http_status, int is_quiet);
int demq_api(struct demq_ctx *ctx, const char *method, const char *path, json_t *body,
             json_t **out);
/* Appends "&k=v" (v URL-escaped) to q if v is not NULL. */
void demq_url_add(struct demq_ctx *ctx, char *q, size_t cap, const char *k, const char *v);
/* The daemon's state directory (from /v1/status: it may run in another directory). */
int demq_daemon_state_dir(struct demq_ctx *ctx, char *out, size_t cap);
void demq_http_cleanup(struct demq_ctx *ctx);

/* ---- select.c: which jobs a command means ----------------------------------------------- */

struct demq_filter {
    const char *state, *sweep, *mu, *gamma; /* as typed; NULL: any */
    const char *executor;                   /* "local" or "slurm" (the last attempt's) */
};
/* One job by id (the number ls prints) or key: *job is the reply's job object (caller
 * decrefs), NULL on failure (message printed). */
int demq_get_job(struct demq_ctx *ctx, const char *id, json_t **job);
/* Every job matching the filter, all pages, in submission order: a new array in *jobs. */
int demq_list_jobs(struct demq_ctx *ctx, const struct demq_filter *f, json_t **jobs);
/* The jobs named by ids[0 .. n_ids) or else every job of sweep; one of them is required, not
 * both. With is_keep_going, an id that names no job is reported (one line) and counted in
 * *n_missing, and the others are still selected; otherwise the first failure ends it. */
int demq_select_jobs(struct demq_ctx *ctx, char **ids, int n_ids, const char *sweep,
                     int is_keep_going, json_t **jobs, int *n_missing);

/* ---- format.c: what people read ---------------------------------------------------------- */

void demq_print_json(json_t *j);
double demq_num(json_t *o, const char *k);
const char *demq_str(json_t *o, const char *k);
long long demq_int(json_t *o, const char *k);
/* the shortest %g that reads back to the same double (0.1, not 0.10000000000000001) */
void demq_fprint_real(FILE *f, double x);
void demq_fmt_eta(char *out, size_t cap, double s);
int demq_is_done_state(const char *state);
/* cycles done and total of a job (total from the progress, else the job's cycles) */
void demq_job_cycles(json_t *job, long long *done, long long *total);
/* the state to show: a running job still jamming its packing is "starting" */
const char *demq_shown_state(json_t *job);
/* The job table of ls and the quickstart: which columns, in order. */
#define DEMQ_TABLE_MAX 32
struct demq_table {
    int col[DEMQ_TABLE_MAX];
    int n;
};
/* id, key, mu, Gamma, seed, state, cycle/total, phi, rate, ETA, priority, sweep */
void demq_table_default(struct demq_table *t);
/* "id,state,phi": 0, or -1 with the first name that is no column in bad */
int demq_table_parse(struct demq_table *t, const char *spec, char *bad, size_t cap);
const char *demq_table_names(void); /* "id, key, ..." for messages and help */
void demq_print_header(const struct demq_table *t);
void demq_print_row(const struct demq_table *t, json_t *job);
/* The job's directory into out: the API's "dir" (the daemon's jobs root, which --jobs-root
 * may put on a shared filesystem), else <state_dir>/jobs/<key> (a daemon before schema 2): 0,
 * or a message and DEMQ_RC_FAILED if it does not fit. */
int demq_job_dir(char *out, size_t cap, const char *state_dir, json_t *job);

/* ---- sweepfile.c, dryrun.c: demq sweep --file, --dry-run -------------------------------- */

/* A sweep as text, from the command line and then from --file for what the line left out; the
 * contract checks both alike (jobs.c). */
struct demq_sweep_spec {
    const char *name, *lists[3]; /* mu, gamma, seeds */
    const char *name_label;      /* NULL: "--name" */
    const char *list_label[3];   /* NULL: "--mu", "--gamma", "--seeds" */
    struct demq_job_opts jo;
    char *owned[64]; /* what the file's reading allocated */
    int n_owned;
};
/* Fills what spec lacks from the JSON file at path: 0, or DEMQ_RC_USAGE with a message naming
 * the file and the key. */
int demq_sweep_file_load(struct demq_ctx *ctx, const char *path, struct demq_sweep_spec *spec);
void demq_sweep_spec_release(struct demq_sweep_spec *spec);
/* The sweep's cost (req: the request demq sweep would send, p: its checked parameters): jobs,
 * DEM steps and core-hours at the speed `demq-engine bench` measures here. */
int demq_sweep_dry_run(struct demq_ctx *ctx, json_t *req, struct demq_job_params *p);

/* ---- proc.c: other programs and files ---------------------------------------------------- */

void demq_sleep_ms(long ms);
/* dir and its missing parents (mkdir -p): 0, or -1 with errno */
int demq_mkdir_p(const char *dir, mode_t mode);
/* calloc, or a message and exit 71 (EX_OSERR): the client cannot go on without memory */
void *demq_xcalloc(size_t n, size_t size);
/* The directory of this executable into out: 0, or -1 if unknown. */
int demq_self_dir(char *out, size_t cap);
/* A script of scripts/ ($ENV, demq-NAME next to demq, or the source tree of a build tree):
 * its path into script, or "" if none is found. */
void demq_find_script(const char *name, const char *env_name, char *script, size_t cap);
/* Runs argv (argv[0] a path) and waits; stdout to /dev/null if is_quiet. Returns its exit
 * status, 127 if it could not be started, 128 + N if signal N ended it. */
int demq_run_wait(char *const argv[], int is_quiet);

/* ---- the commands, one family per file --------------------------------------------------- */

int demq_cmd_submit(struct demq_ctx *ctx, int argc, char **argv);     /* jobs.c */
int demq_cmd_sweep(struct demq_ctx *ctx, int argc, char **argv);      /* jobs.c */
int demq_cmd_ls(struct demq_ctx *ctx, int argc, char **argv);         /* jobs.c */
int demq_cmd_sweeps(struct demq_ctx *ctx, int argc, char **argv);     /* jobs.c */
int demq_cmd_show(struct demq_ctx *ctx, int argc, char **argv);       /* show.c */
int demq_cmd_rm(struct demq_ctx *ctx, int argc, char **argv);         /* rm.c */
int demq_cmd_cancel(struct demq_ctx *ctx, int argc, char **argv);     /* actions.c */
int demq_cmd_hold(struct demq_ctx *ctx, int argc, char **argv);       /* actions.c */
int demq_cmd_release(struct demq_ctx *ctx, int argc, char **argv);    /* actions.c */
int demq_cmd_retry(struct demq_ctx *ctx, int argc, char **argv);      /* actions.c */
int demq_cmd_priority(struct demq_ctx *ctx, int argc, char **argv);   /* actions.c */
int demq_cmd_logs(struct demq_ctx *ctx, int argc, char **argv);       /* logs.c */
int demq_cmd_watch(struct demq_ctx *ctx, int argc, char **argv);      /* watch.c */
int demq_cmd_export(struct demq_ctx *ctx, int argc, char **argv);     /* export.c */
int demq_cmd_analyze(struct demq_ctx *ctx, int argc, char **argv);    /* analyze.c */
int demq_cmd_daemon(struct demq_ctx *ctx, int argc, char **argv);     /* daemon.c */
int demq_cmd_quickstart(struct demq_ctx *ctx, int argc, char **argv); /* quickstart.c */

/* completion.c: the bash or zsh completion script of the command table on stdout */
int demq_completion(const char *shell, const struct demq_cmd *cmds, size_t n_cmds);

/* watch.c: follow the jobs of sweep (NULL: all) until none is queued or running */
int demq_watch(struct demq_ctx *ctx, const char *sweep, double interval_s);
/* export.c: the per-job rows of sweep (NULL: all jobs) on f, as fmt "csv" or "json" */
int demq_export_jobs(struct demq_ctx *ctx, FILE *f, const char *sweep, const char *fmt);
/* daemon.c: a daemon on the context's state directory unless one answers already */
int demq_daemon_start(struct demq_ctx *ctx, const char *workers);

#endif
