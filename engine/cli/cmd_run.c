/* cmd_run.c - demq-engine run: the options of one whole cyclic-shear job and the exit status
 * of each way it ends (schema/job.md). The job itself is libdemq-job (job/dem_job.h); the
 * job's parameters are the contract's table (schema/contract/), so an option the daemon
 * accepts is one the engine accepts. SIGTERM, SIGINT and SIGUSR1 make the job checkpoint and
 * exit 75.
 */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "dem_job.h"

static const char run_usage[] =
    "usage: demq-engine run --job-dir DIR --mu MU --gamma G --seed S [options]\n"
    "\n"
    "Runs one quasi-static cyclic-shear job at constant pressure (docs/shear.md): jams N\n"
    "disks from the seed (or reads --packing), makes the 4a boundary layers, and shears the\n"
    "cell gamma = 0 -> G -> 0 -> -G -> 0 per cycle at |gammadot| = I sqrt(P), the barostat\n"
    "holding the pressure of the mobile disks at P. Records one stroboscopic frame per cycle\n"
    "(gamma = 0) under DIR/traj/ (H5MD), progress in DIR/progress, and DIR/result.json when\n"
    "done. A finished job directory is never rewritten.\n"
    "\n"
    "  --job-dir DIR          job directory (created if missing; its parent must exist)\n"
    "  --mu MU                friction coefficient (>= 0)\n"
    "  --gamma G              strain amplitude Gamma, in (0, 1]\n"
    "  --seed S               seed of the jammed packing (non-negative integer)\n"
    "  --n N                  number of disks (default 5000; at least about 200 for the layers)\n"
    "  --pressure P           target pressure in units of k_n (default 4e-3)\n"
    "  --inertial-number I    I = gammadot a / sqrt(P / rho) (default 2e-4)\n"
    "  --cycles C             number of cycles (at most 10000)\n"
    "  --strain S             or: accumulated strain 4 G C (default 600; capped at 10000 cycles)\n"
    "  --packing FILE         start from this packing (HDF5 from 'jam', or a LAMMPS data file)\n"
    "  --hires-cycles LIST    cycles also recorded every delta gamma = 0.002, e.g. 10,100-102;\n"
    "                         cycle c is the one from t_w = c to c + 1\n"
    "  --barostat-time T      barostat response time (default: the time to shear by 5e-4,\n"
    "                         within [t_col, t_acoustic]; docs/shear.md)\n"
    "  --progress-fd FD       also write progress records as JSON lines to descriptor FD\n"
    "  --progress-interval S  seconds between progress records (default 2)\n"
    "  --skin S               neighbour-list skin (default 0.3; results do not depend on it)\n"
    "  --segment-frames F     stroboscopic frames per trajectory file (default: about 2 MiB of\n"
    "                         positions, 512 frames at N = 256, 26 at N = 5000)\n"
    "  --checkpoint-every K   checkpoint every K cycles (default 1), but not sooner than\n"
    "  --checkpoint-min-wall S  S seconds of work after the last one (default 30; 0: every K\n"
    "                         cycles whatever they cost), which keeps checkpoints under 0.1%\n"
    "                         of the run when cycles are short\n"
    "  --checkpoint-wall S    and at least every S seconds of work (default 600)\n"
    "  --exit-after-steps N   checkpoint and exit 75 once the run reaches step N (tests,\n"
    "                         scheduling)\n"
    "  --exit-after-jam-steps N  checkpoint the jam and exit 75 once jamming has run N DEM\n"
    "                         steps (tests)\n"
    "  --threads T            threads of the DEM steps, jamming included (default 1; at most\n"
    "                         one per 2500 disks): the same files bit for bit with any T,\n"
    "                         also across a resume; worth it from about 10000 disks\n"
    "\n"
    "Checkpoints (DIR/checkpoints/, the newest two kept) hold the whole state; run again on the\n"
    "same DIR (no other option needed) to resume from the newest valid one, bit for bit as if\n"
    "never stopped. SIGTERM, SIGINT or SIGUSR1: checkpoint at the next step and exit 75;\n"
    "while jamming, the jam is checkpointed (DIR/jam-checkpoint.h5) within 2e7 / N DEM steps\n"
    "and resumes, bit for bit too.\n"
    "\n"
    "exit status: 0 finished (or already finished), 64 usage, 65 bad parameters or parameters\n"
    "that conflict with the job's params.json or a job of another engine version, 66\n"
    "--packing missing, 69 another engine is running this job directory (its lock), 75\n"
    "checkpointed (resume me), 1 internal or I/O error (e.g. disk full: the previous\n"
    "checkpoint is intact).\n"
    "\n"
    "example: demq-engine run --job-dir runs/mu0.1-G0.05-s1 --mu 0.1 --gamma 0.05 --seed 1\n";

struct run_opts {
    const char *job_dir;
    struct demq_job_params p; /* what the command line gave (p.given) */
    struct dem_job_opts j;
    uint64_t exit_after_steps; /* checkpoint and exit 75 at this step (0: never) */
};

/* What follows the contract's message for a value out of its range, where the range has a
 * reason the message does not say. */
static const char *range_reason(const struct demq_param *def, const char *text)
{
    uint64_t v;
    if (demq_parse_u64(text, &v))
        return "";
    if (def == &demq_param_table[DEMQ_P_N] && v < DEMQ_N_MIN)
        return ": a cell of fewer disks is too small for boundary layers of 4a";
    if (def == &demq_param_table[DEMQ_P_CYCLES] && v > DEMQ_CYCLES_MAX)
        return ": 10000 cycles is the cap";
    return "";
}

/* A job parameter, by the contract: text that is no value of its kind is a usage error (64),
 * a value out of range a bad parameter (65). */
static int set_param(const struct dem_cli_opt *opt, const char *text)
{
    const struct demq_param *def = opt->ctx;
    char err[512];
    int rc = demq_job_params_set_text(opt->value, def, def->option, text, err, sizeof err);
    if (rc == -EDOM)
        return dem_cli_fail(DEMQ_EXIT_DATAERR, "run", "%s%s", err, range_reason(def, text));
    if (rc == -ENOMEM)
        return dem_cli_fail(DEMQ_EXIT_INTERNAL, "run", "out of memory");
    return rc ? dem_cli_fail(DEMQ_EXIT_USAGE, "run", "%s", err) : 0;
}

static int set_progress_fd(const struct dem_cli_opt *opt, const char *text)
{
    uint64_t fd;
    int rc = dem_cli_parse_u64("--progress-fd", text, &fd);
    if (!rc && (fd > 1024 || fcntl((int)fd, F_GETFD) < 0))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "run", "--progress-fd %llu is not an open descriptor",
                          (unsigned long long)fd);
    *(int *)opt->value = (int)fd;
    return rc;
}

/* The checks of how to run (the job's own checks are the contract's and the job's). */
static int check_opts(const struct run_opts *o)
{
    const struct dem_job_opts *j = &o->j;
    if (!(j->progress_interval_s > 0.0))
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run", "--progress-interval must be > 0");
    if (j->checkpoint_every_cycles == 0)
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run", "--checkpoint-every must be at least 1");
    if (!(j->checkpoint_wall_s > 0.0))
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run", "--checkpoint-wall must be > 0");
    if (!(j->checkpoint_min_wall_s >= 0.0))
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run", "--checkpoint-min-wall must be >= 0");
    if (!o->job_dir)
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run",
                            "--job-dir is required; see 'demq-engine run --help'");
    const unsigned both = 1u << DEMQ_P_CYCLES | 1u << DEMQ_P_STRAIN;
    if ((o->p.given & both) == both)
        return dem_cli_fail(DEMQ_EXIT_USAGE, "run", "give --cycles or --strain, not both");
    return 0;
}

#define RUN_OWN_OPTS 9

static int parse(int argc, char **argv, struct run_opts *o)
{
    memset(o, 0, sizeof *o);
    demq_job_params_init(&o->p);
    dem_job_opts_defaults(&o->j);
    struct dem_job_opts *j = &o->j;
    struct dem_cli_opt opts[DEMQ_P_COUNT + RUN_OWN_OPTS + 1] = {
        {"job-dir", DEM_CLI_STRING, &o->job_dir, NULL, NULL, NULL},
        {"progress-fd", DEM_CLI_CALL, &j->progress_fd, NULL, set_progress_fd, NULL},
        {"progress-interval", DEM_CLI_REAL, &j->progress_interval_s, NULL, NULL, NULL},
        {"checkpoint-every", DEM_CLI_COUNT, &j->checkpoint_every_cycles, NULL, NULL, NULL},
        {"checkpoint-wall", DEM_CLI_REAL, &j->checkpoint_wall_s, NULL, NULL, NULL},
        {"checkpoint-min-wall", DEM_CLI_REAL, &j->checkpoint_min_wall_s, NULL, NULL, NULL},
        {"exit-after-steps", DEM_CLI_COUNT, &o->exit_after_steps, NULL, NULL, NULL},
        {"exit-after-jam-steps", DEM_CLI_COUNT, &j->jam_stop_after, NULL, NULL, NULL},
        {"threads", DEM_CLI_THREADS, &j->threads, NULL, NULL, NULL}};
    /* the job's parameters: one option each, as the contract names them */
    for (size_t i = 0; i < DEMQ_P_COUNT; i++) {
        const struct demq_param *def = &demq_param_table[i];
        opts[RUN_OWN_OPTS + i] =
            (struct dem_cli_opt){def->option + 2, DEM_CLI_CALL, &o->p, NULL, set_param, def};
    }
    int rc = dem_cli_parse("run", run_usage, argc, argv, opts, NULL);
    return rc ? rc : check_opts(o);
}

/* Signals: SIGTERM, SIGINT and SIGUSR1 ask for a checkpoint at the next step and exit 75;
 * while jamming, for a checkpoint of the jam (issue 16: exit 75 always means a checkpoint was
 * written). A stop that comes while the job is loaded or finished is honoured at the next step,
 * or not at all if the job finishes first (exit 0). */
static volatile sig_atomic_t stop_requested;

static void on_stop(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static void install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGUSR1, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
}

static void note(const char *msg)
{
    fprintf(stderr, "demq-engine run: %s\n", msg);
}

/* The exit status of a job's error (schema/job.md): the job is wrong (65), its packing is
 * missing (66), another engine holds its directory (69), or anything else (1: retried). */
static int job_fail(const struct dem_job *j, int err)
{
    const int status = err == DEM_EINVAL || err == DEM_EFORMAT ? DEMQ_EXIT_DATAERR
                       : err == DEM_ENOINPUT                   ? DEMQ_EXIT_NOINPUT
                       : err == DEM_ELOCKED                    ? DEMQ_EXIT_LOCKED
                                                               : DEMQ_EXIT_INTERNAL;
    return dem_cli_fail(status, "run", "%s", j->errmsg);
}

/* Start (or resume), steps until done or stopped, finish. */
static int run(struct dem_job *j, uint64_t exit_after_steps)
{
    int err = dem_job_start(j);
    if (err)
        return job_fail(j, err);
    if (j->is_suspended)
        return dem_cli_fail(DEMQ_EXIT_CHECKPOINTED, "run",
                            "checkpointed while jamming, at DEM step %llu; exit %d (resume me)",
                            (unsigned long long)j->jam_steps, DEMQ_EXIT_CHECKPOINTED);
    while (!dem_job_is_done(j)) {
        if (stop_requested || (exit_after_steps && j->s.step >= exit_after_steps)) {
            err = dem_job_suspend(j);
            if (err)
                return job_fail(j, err);
            return dem_cli_fail(DEMQ_EXIT_CHECKPOINTED, "run",
                                "checkpointed at cycle %llu, step %llu; exit %d (resume me)",
                                (unsigned long long)j->sh.cycle, (unsigned long long)j->s.step,
                                DEMQ_EXIT_CHECKPOINTED);
        }
        err = dem_job_step(j, exit_after_steps ? exit_after_steps - j->s.step : UINT64_MAX);
        if (err)
            return job_fail(j, err);
    }
    json_t *result;
    err = dem_job_finish(j, &result);
    return err ? job_fail(j, err) : dem_cli_print_json(result);
}

int dem_cmd_run(int argc, char **argv)
{
    struct run_opts o;
    int rc = parse(argc, argv, &o);
    const unsigned required = 1u << DEMQ_P_MU | 1u << DEMQ_P_GAMMA | 1u << DEMQ_P_SEED;
    if (!rc && !dem_job_exists(o.job_dir) && (o.p.given & required) != required)
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "run",
                          "a new job needs --mu, --gamma and --seed; see 'demq-engine run "
                          "--help'");
    if (rc) {
        demq_job_params_release(&o.p);
        return rc == DEM_CLI_HELP ? 0 : rc;
    }
    o.j.stop = &stop_requested;
    o.j.note = note;
    struct dem_job j;
    int err = dem_job_open(&j, o.job_dir, &o.p, &o.j);
    if (err) {
        rc = job_fail(&j, err);
    } else if (j.is_finished) {
        fprintf(stderr, "demq-engine run: job '%s' is finished (result.json); nothing to do\n",
                j.dir);
    } else {
        install_signals();
        rc = run(&j, o.exit_after_steps);
    }
    dem_job_release(&j);
    demq_job_params_release(&o.p);
    return rc;
}
