/* main.c - demq, the client: a git-style command table over demqd's HTTP/JSON API
 * (schema/api.md), spoken with libcurl on the daemon's Unix socket. It never opens the queue
 * database and never parses trajectories: what it shows comes from the API, plus the job
 * directory's small JSON files and attempt logs when the state directory is on this machine.
 * Exit status: 0 ok, 1 a failure reported by the daemon, 2 usage, 69 daemon unreachable. */
#include "demq.h"

#include <string.h>

#define COMMON_HELP                                                                                \
    "\nCommon options, before or after the command: --socket PATH, --state-dir DIR (where the\n"   \
    "daemon is: 'demq --help'), --json, --help.\n"
#define COMMON_HELP_NO_JSON                                                                        \
    "\nCommon options, before or after the command: --socket PATH, --state-dir DIR (where the\n"   \
    "daemon is: 'demq --help'), --help.\n"

static const struct demq_cmd cmds[] = {
    {"submit", demq_cmd_submit, "submit one job",
     "usage: demq submit --mu X --gamma X --seed N [--n N] [--cycles N | --strain X]\n"
     "                   [--pressure X] [--inertial-number X] [--priority N] [--packing FILE]\n"
     "                   [--hires-cycles LIST] [--sweep NAME]\n"
     "Submits one point; the same point again is the existing job.\n"
     "example: demq submit --mu 0.1 --gamma 0.05 --seed 1 --n 256 --cycles 3\n" COMMON_HELP,
     NULL},
    {"sweep", demq_cmd_sweep, "submit a grid mu x Gamma x seeds",
     "usage: demq sweep --name NAME --mu LIST --gamma LIST --seeds LIST [job options of submit]\n"
     "       demq sweep --file F [the options above, which override the file's] [--dry-run]\n"
     "LIST: values separated by commas; --seeds also takes ranges (1-5,8). Prints how many\n"
     "jobs are new and how many existed.\n"
     "--file F: the sweep as a JSON object: \"name\", \"mu\", \"gamma\", \"seeds\" (arrays of\n"
     "numbers, or a LIST as a string: \"1-4\"), any job option by its API name (\"n\",\n"
     "\"strain\", \"cycles\", \"inertial_number\", \"pressure\", ...), \"priority\" and a\n"
     "\"comment\" (campaigns/README.md). Checked as the options are; a bad file is a usage error.\n"
     "--dry-run: submits nothing and needs no daemon: prints the jobs, the DEM steps of shear and\n"
     "the core-hours at the speed a short 'demq-engine bench' measures on this CPU (one thread;\n"
     "jamming not counted).\n"
     "example: demq sweep --name fig2 --mu 0,0.1,1 --gamma 0.01,0.02 --seeds 1-5\n"
     "example: demq sweep --file campaigns/reduced.json --dry-run\n" COMMON_HELP,
     NULL},
    {"ls", demq_cmd_ls, "list jobs",
     "usage: demq ls [--state S] [--sweep NAME] [--mu X] [--gamma X] [--executor E]\n"
     "               [--format COLS | --json]\n"
     "A table: id, key, mu, Gamma, seed, state, cycle/total, phi, rate (steps/s), ETA,\n"
     "priority and sweeps. --format COLS picks the columns, in order, as squeue -o does:\n"
     "names separated by commas from id, key, mu, gamma, seed, state, cycles, phi, rate,\n"
     "eta, priority, sweep, n, pressure, inertial, attempts, failures, executor, slurm (the\n"
     "Slurm job id of the last attempt), node.\n"
     "E: local or slurm, the executor of the job's last attempt.\n"
     "S: queued, starting, running, succeeded, failed, cancelled or held, in any letter case,\n"
     "as the state column shows it (starting: running, still jamming or loading its packing).\n"
     "example: demq ls --sweep fig2 --state running\n"
     "         demq ls --format id,mu,gamma,seed,state,phi\n" COMMON_HELP,
     NULL},
    {"sweeps", demq_cmd_sweeps, "list sweeps, with their jobs' states",
     "usage: demq sweeps [--json]\n"
     "One line per sweep: its number of jobs, and how many are queued, running, succeeded,\n"
     "failed, cancelled or held.\n"
     "example: demq sweeps\n" COMMON_HELP,
     NULL},
    {"show", demq_cmd_show, "one job: parameters, attempts, progress, paths",
     "usage: demq show ID [--json]\n"
     "ID: the id of 'demq ls', the 16-digit key, or enough of its first digits (at least 4)\n"
     "to name one job, as git abbreviates hashes; the same in every command that takes IDs.\n"
     "Each attempt is shown with where it resumed from and, if the engine failed, its error\n"
     "line (read from the job directory when the state directory is on this machine).\n"
     "example: demq show 3\n" COMMON_HELP,
     NULL},
    {"watch", demq_cmd_watch, "follow progress until the jobs are done",
     "usage: demq watch [--sweep NAME] [--interval SEC]\n"
     "Progress bars per job and overall, redrawn in place on a terminal; one line per change\n"
     "otherwise. Exits when no watched job is queued or running. A daemon that stops\n"
     "answering (a restart, a crash) is waited for: watch says so, and goes on when it is back.\n"
     "A job still jamming its packing shows the jam: its pressure against the target, how far\n"
     "it is and the jam's ETA; the total's ETA is then a lower bound, and says so.\n"
     "example: demq watch --sweep fig2\n" COMMON_HELP_NO_JSON,
     "it draws for people; 'demq ls --json' has the data"},
    {"cancel", demq_cmd_cancel, "cancel jobs",
     "usage: demq cancel ID... | --sweep NAME\n"
     "A running job checkpoints and stops. With --sweep, jobs already finished are skipped.\n"
     "example: demq cancel 3 4\n" COMMON_HELP,
     NULL},
    {"hold", demq_cmd_hold, "hold jobs (a running one checkpoints)",
     "usage: demq hold ID... | --sweep NAME\nexample: demq hold --sweep fig2\n" COMMON_HELP, NULL},
    {"release", demq_cmd_release, "release held jobs",
     "usage: demq release ID... | --sweep NAME\nexample: demq release --sweep fig2\n" COMMON_HELP,
     NULL},
    {"retry", demq_cmd_retry, "queue failed or cancelled jobs again",
     "usage: demq retry ID... | --sweep NAME\nexample: demq retry 7\n" COMMON_HELP, NULL},
    {"priority", demq_cmd_priority, "set jobs' priority (higher first)",
     "usage: demq priority N ID... | demq priority N --sweep NAME\n"
     "example: demq priority 10 3 4\n" COMMON_HELP,
     NULL},
    {"rm", demq_cmd_rm, "remove finished jobs or a sweep from the queue",
     "usage: demq rm ID... [--purge] | demq rm --sweep NAME [--purge]\n"
     "Succeeded, failed and cancelled jobs leave the queue (cancel others first). Their\n"
     "directories are kept (the files stay yours; the same job submitted again finds its\n"
     "result there) unless --purge deletes them. --sweep: the sweep's finished jobs; those\n"
     "also in another sweep stay there; the sweep goes when no job is left in it.\n"
     "example: demq rm --sweep test --purge\n" COMMON_HELP,
     NULL},
    {"logs", demq_cmd_logs, "print an attempt's log",
     "usage: demq logs ID [--attempt N] [--follow]\n"
     "The engine's stderr of attempt N (default the last), read from the daemon's state\n"
     "directory (this machine only); --follow waits for more while the attempt runs.\n"
     "example: demq logs 3 --follow\n" COMMON_HELP_NO_JSON,
     "a log is the engine's text"},
    {"export", demq_cmd_export, "per-job summaries as CSV or JSON",
     "usage: demq export [--sweep NAME] [--format csv|json]\n"
     "One row per job: its parameters and state, and, for finished jobs, the final observables\n"
     "of result.json (phi, pressure over the last cycle, Z, wall time). Per-cycle observables\n"
     "are not exported: they live in each job's trajectory (the 'dir' column).\n"
     "example: demq export --sweep fig2 > fig2.csv\n" COMMON_HELP,
     NULL},
    {"analyze", demq_cmd_analyze, "the paper's observables and figures of jobs or a sweep",
     "usage: demq analyze ID... | --sweep NAME [--output DIR] [--transient X] [--no-plot]\n"
     "Runs 'demq-engine analyze' on each job that has a trajectory (a running job: the cycles\n"
     "so far), writing JOB_DIR/analysis.h5 and analysis-cycles.csv (schema/analysis.md); for a\n"
     "sweep or several jobs also 'demq-engine analyze-sweep' into DIR/sweep.h5 and sweep.csv\n"
     "(phi_f and the compaction rate; per mu Gamma_opt and Gamma_nc with seed-bootstrap\n"
     "intervals, Gamma_C, Gamma_ela; docs/analysis.md); then draws the paper's panels with\n"
     "scripts/plot-analysis into DIR/figures/ (Debian's python3-matplotlib and python3-h5py;\n"
     "without them it says how to get them).\n"
     "DIR defaults to <state-dir>/analysis/NAME (or job-KEY, or selection). --transient X:\n"
     "the G_s window and the sweep's rate fit start at t_w Gamma >= X (default 20, the\n"
     "paper's; a run too short for it is fitted over its last half, with a warning).\n"
     "Runs where the daemon runs: it reads the state directory's files.\n"
     "example: demq analyze --sweep fig2\n" COMMON_HELP_NO_JSON,
     "its results are files: analysis.h5, sweep.h5, sweep.csv"},
    {"quickstart", demq_cmd_quickstart,
     "a daemon, a small demonstration sweep, watched, summarised",
     "usage: demq quickstart [--workers N] [--n 500] [--cycles 10] [--packing FILE]\n"
     "Starts a daemon on the state directory if none answers, submits the sweep 'quickstart'\n"
     "(mu 0.1 and 1, Gamma 0.02, 0.05, 0.1, seed 1, N 500, 10 cycles, I = 0.01: a few minutes\n"
     "on 2 cores), watches it, prints a summary table and writes it to\n"
     "<state-dir>/quickstart.csv (one row per job, as 'demq export'), and draws phi(t_w)\n"
     "with scripts/plot-phi (Debian's python3-matplotlib and python3-h5py) into\n"
     "<state-dir>/phi.png; without them it says how to get them.\n"
     "example: demq quickstart\n" COMMON_HELP_NO_JSON,
     "its summary for scripts is quickstart.csv; 'demq export --json' is JSON"},
    {"daemon", demq_cmd_daemon, "start, stop or ask the daemon",
     "usage: demq daemon start [--workers N] | stop | status\n"
     "start: runs demqd (beside demq, ../daemon/, or $DEMQD) in the background on the state\n"
     "directory and waits until it answers. stop: SIGTERM; workers checkpoint; waits until it\n"
     "has exited. status: the daemon and its job counts.\n"
     "example: demq daemon start --workers 2\n" COMMON_HELP,
     NULL},
};

#define N_CMDS (sizeof cmds / sizeof cmds[0])

static void main_help(FILE *f)
{
    fprintf(f, "usage: demq [--socket PATH | --state-dir DIR] [--json] COMMAND [OPTIONS]\n"
               "       demq --version | --help | help COMMAND | --completion bash|zsh\n\n"
               "Commands:\n");
    for (size_t i = 0; i < N_CMDS; i++)
        fprintf(f, "  %-11s %s\n", cmds[i].name, cmds[i].summary);
    fprintf(f, "\nWhere the daemon is, the first rule that is set: --socket PATH, $DEMQ_SOCKET,\n"
               "--state-dir DIR (its DIR/demqd.sock), $DEMQ_STATE, the config file\n"
               "$XDG_CONFIG_HOME/demq/config or ~/.config/demq/config (lines 'state-dir = DIR'\n"
               "or 'socket = PATH', absolute or ~/...), else the per-user default\n"
               "$XDG_STATE_HOME/demq or ~/.local/state/demq. 'demq daemon status' says which.\n"
               "The options --socket, --state-dir, --json and --help go before or after the\n"
               "command. 'demq COMMAND --help' for more.\n"
               "Exit status: 0 ok, 1 failure reported by the daemon, 2 usage, 69 no daemon.\n"
               "example: demq daemon start && demq sweep --name s --mu 0,1 --gamma 0.05 "
               "--seeds 1-2 && demq watch\n");
}

static const struct demq_cmd *find_cmd(const char *name)
{
    for (size_t i = 0; i < N_CMDS; i++)
        if (!strcmp(name, cmds[i].name))
            return &cmds[i];
    return NULL;
}

/* "'sumbit' is not a command (did you mean 'submit'?)" */
static int not_a_command(const struct demq_ctx *ctx, const char *name)
{
    const char *names[N_CMDS + 1];
    for (size_t i = 0; i < N_CMDS; i++)
        names[i] = cmds[i].name;
    names[N_CMDS] = "help";
    const char *s = demq_suggest(name, names, N_CMDS + 1);
    if (s)
        return demq_usage_error(ctx, "'%s' is not a command (did you mean '%s'?)", name, s);
    return demq_usage_error(ctx, "'%s' is not a command", name);
}

/* demq help [COMMAND] */
static int help(const struct demq_ctx *ctx, int argc, char **argv)
{
    if (argc < 2) {
        main_help(stdout);
        return 0;
    }
    const struct demq_cmd *cmd = find_cmd(argv[1]);
    if (!cmd)
        return not_a_command(ctx, argv[1]);
    printf("%s", cmd->help);
    return 0;
}

/* One option before the command; "--name=value" or "--name value". Returns 1 if a was one
 * of them (*i past it), 0 if not, or an exit status (as a negative number). */
static int global_value(struct demq_ctx *ctx, const char *name, const char **val, int argc,
                        char **argv, int *i)
{
    size_t len = strlen(name);
    const char *a = argv[*i];
    if (strncmp(a, name, len) || (a[len] && a[len] != '='))
        return 0;
    if (a[len] == '=') {
        *val = a + len + 1;
    } else if (*i + 1 < argc) {
        *val = argv[++*i];
    } else {
        demq_usage_error(ctx, "option '%s' needs a value", name);
        return -DEMQ_RC_USAGE;
    }
    return 1;
}

/* The options before the command: *i is left at the command (or argc). */
static int global_opts(struct demq_ctx *ctx, int argc, char **argv, int *i, int *is_version,
                       const char **completion)
{
    for (; *i < argc && argv[*i][0] == '-'; ++*i) {
        const char *a = argv[*i];
        int got = global_value(ctx, "--socket", &ctx->socket_opt, argc, argv, i);
        if (!got)
            got = global_value(ctx, "--state-dir", &ctx->state_dir_opt, argc, argv, i);
        if (!got)
            got = global_value(ctx, "--completion", completion, argc, argv, i);
        if (got < 0)
            return -got;
        if (got)
            continue;
        if (!strcmp(a, "--json"))
            ctx->is_json = 1;
        else if (!strcmp(a, "--help") || !strcmp(a, "-h"))
            ctx->is_help = 1;
        else if (!strcmp(a, "--version"))
            *is_version = 1;
        else if (!strcmp(a, "--")) {
            ++*i;
            break;
        } else
            return demq_usage_error(ctx, "unknown option '%s'", a);
    }
    return 0;
}

static int run(struct demq_ctx *ctx, int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_NOTHING);
    int rc = ctx->cmd->fn(ctx, argc, argv);
    demq_http_cleanup(ctx);
    curl_global_cleanup();
    return rc;
}

int main(int argc, char **argv)
{
    struct demq_ctx ctx = {.cmd = NULL};
    const char *completion = NULL;
    int i = 1, is_version = 0, rc = global_opts(&ctx, argc, argv, &i, &is_version, &completion);
    if (rc)
        return rc;
    if (is_version) {
        printf("demq %s\n", DEMQ_VERSION);
        return 0;
    }
    if (completion)
        return demq_completion(completion, cmds, N_CMDS);
    if (i == argc) {
        main_help(ctx.is_help ? stdout : stderr);
        return ctx.is_help ? 0 : DEMQ_RC_USAGE;
    }
    if (!strcmp(argv[i], "help"))
        return help(&ctx, argc - i, argv + i);
    if (!(ctx.cmd = find_cmd(argv[i])))
        return not_a_command(&ctx, argv[i]);
    return run(&ctx, argc - i, argv + i);
}
