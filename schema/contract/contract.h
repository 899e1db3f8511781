/* contract.h - the contract of demq's three programs, written once: a job's parameters (names,
 * options, defaults, ranges, canonical form, key), the one cycle-list parser, the engine's exit
 * codes and what the daemon makes of them, the progress record, and the names of the files in
 * a job directory (schema/job.md). demq-engine, demqd and demq all link this library, so they
 * cannot disagree about what a job is.
 *
 * Pure functions over jansson values and text: no files, no loop, no physics. Errors are 0 or a
 * negative errno (-EINVAL malformed, -EDOM out of range, -ENOENT unknown name, -ENOMEM,
 * -ENAMETOOLONG) with a message in a caller's buffer, in git's style (lower case, no full
 * stop). */
#ifndef DEMQ_CONTRACT_H
#define DEMQ_CONTRACT_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

/* ---- exit codes of `demq-engine` (sysexits values) ------------------------------------ */

enum demq_exit {
    DEMQ_EXIT_OK = 0,
    DEMQ_EXIT_INTERNAL = 1,      /* run: internal or I/O error (disk full...): retried */
    DEMQ_EXIT_USAGE = 64,        /* EX_USAGE: bad command line */
    DEMQ_EXIT_DATAERR = 65,      /* EX_DATAERR: bad parameters or input data */
    DEMQ_EXIT_NOINPUT = 66,      /* EX_NOINPUT: an input file is missing */
    DEMQ_EXIT_LOCKED = 69,       /* EX_UNAVAILABLE: run: another engine holds the job directory */
    DEMQ_EXIT_SOFTWARE = 70,     /* EX_SOFTWARE: internal error (commands other than run) */
    DEMQ_EXIT_CANTCREAT = 73,    /* EX_CANTCREAT: an output was not written */
    DEMQ_EXIT_CHECKPOINTED = 75, /* EX_TEMPFAIL: checkpointed on request: resume it */
};

/* What an attempt's end means for its job (schema/queue.md). */
enum demq_outcome {
    DEMQ_OUTCOME_SUCCEEDED,    /* exit 0 */
    DEMQ_OUTCOME_CHECKPOINTED, /* exit 75: queue again, no failure counted */
    DEMQ_OUTCOME_REFUSED,      /* exit 64 or 65: the job itself is wrong, never retried */
    DEMQ_OUTCOME_CRASHED,      /* any other exit or a signal: retried with backoff */
    DEMQ_OUTCOME_LOCKED,       /* exit 69: another engine runs the job; this one did nothing:
                                * queue again after a backoff, no failure counted */
};
enum demq_outcome demq_exit_outcome(int exit_status, int term_signal);
/* A few words for an exit status: "usage", "bad parameters", "checkpointed", ... */
const char *demq_exit_reason(int exit_status);

/* ---- a job's parameters ---------------------------------------------------------------- */

#define DEMQ_N_MIN 64 /* the 4a boundary layers need a cell of side > 13.6 a: N >= 34 */
#define DEMQ_N_MAX 10000000
#define DEMQ_CYCLES_MAX 10000
#define DEMQ_DEFAULT_STRAIN 600.0
#define DEMQ_KEY_LEN 16 /* hex digits */

enum demq_param_kind { DEMQ_PARAM_REAL, DEMQ_PARAM_COUNT, DEMQ_PARAM_CYCLES, DEMQ_PARAM_PATH };

/* The fields, one index each (the order of demq_param_table). */
enum demq_param_id {
    DEMQ_P_MU,
    DEMQ_P_GAMMA,
    DEMQ_P_SEED,
    DEMQ_P_N,
    DEMQ_P_PRESSURE,
    DEMQ_P_INERTIAL,
    DEMQ_P_CYCLES,
    DEMQ_P_STRAIN,
    DEMQ_P_HIRES,
    DEMQ_P_PACKING,
    DEMQ_P_BAROSTAT_TIME,
    DEMQ_P_SKIN,
    DEMQ_P_SEGMENT_FRAMES,
    DEMQ_P_COUNT
};

#define DEMQ_PARAM_REQUIRED 1u /* no default: must be given */
#define DEMQ_PARAM_API 2u      /* accepted by the daemon's API (and part of the job's key) */

struct demq_param {
    const char *name;   /* key in params.json and in the API: "inertial_number" */
    const char *option; /* command-line option of demq-engine run and demq: "--inertial-number" */
    const char *what;   /* for messages and help: "the inertial number I" */
    enum demq_param_kind kind;
    unsigned flags;
    double lo, hi; /* range, bounds included unless is_lo_open / is_hi_open */
    int is_lo_open, is_hi_open;
};
extern const struct demq_param demq_param_table[DEMQ_P_COUNT];
/* By JSON name ("inertial_number") or by option ("--inertial-number"); NULL if none. */
const struct demq_param *demq_param_by_name(const char *name);
const struct demq_param *demq_param_by_option(const char *option);

/* One job's values. cycles 0 with has_strain: the length is the strain. */
struct demq_job_params {
    double mu, gamma, pressure, inertial_number, strain, barostat_time, skin;
    uint64_t seed, n, cycles, segment_frames;
    int has_strain;
    char *hires_text; /* the cycle list as given (API and key), or NULL */
    uint64_t *hires;  /* the list parsed: sorted, each once */
    size_t n_hires;
    char *packing;  /* a packing file to start from, or NULL (jammed from the seed) */
    unsigned given; /* bit (1u << id) per field that was set */
};

/* Defaults: mu, gamma and seed unset (required), N 5000, P 4e-3, I 2e-4, strain 600, skin 0.3,
 * barostat_time 0 (automatic), segment_frames 0 (about 2 MiB of positions). */
void demq_job_params_init(struct demq_job_params *p);
void demq_job_params_release(struct demq_job_params *p);
int demq_job_params_copy(struct demq_job_params *dst, const struct demq_job_params *src);
/* One field from a JSON value (the API) or from command-line text. Messages name the field as
 * `label` says: pass def->name for the API ('gamma'), def->option for a command line
 * (--gamma). -EINVAL: not a value of that kind (text that is no number, a bad cycle list);
 * -EDOM: a value out of range (NaN included). */
int demq_job_params_set_json(struct demq_job_params *p, const struct demq_param *def,
                             const char *label, json_t *value, char *err, size_t n_err);
int demq_job_params_set_text(struct demq_job_params *p, const struct demq_param *def,
                             const char *label, const char *text, char *err, size_t n_err);
/* After all fields: the required ones, cycles or strain but not both, every high-resolution
 * cycle inside the run. -EINVAL with a message. Options name fields as on a command line when
 * is_cli. */
int demq_job_params_check(const struct demq_job_params *p, int is_cli, char *err, size_t n_err);
/* The number of cycles the job runs: cycles, or ceil(strain / (4 Gamma)) capped at
 * DEMQ_CYCLES_MAX (*is_capped then says so) and at least 1. */
uint64_t demq_job_params_cycles(const struct demq_job_params *p, int *is_capped);
/* The engine's steps in a quarter shear cycle of amplitude gamma (engine/protocol/shear.c):
 * n_q = round(gamma / (I sqrt(P) dt)), at least 1, dt the engine's time step; 0 if it exceeds
 * 1e15 (the engine refuses such a job). A cycle is 4 n_q steps. */
uint64_t demq_shear_quarter_steps(double gamma, double inertial, double pressure, double dt);
/* The DEM steps of the job's shear: cycles x 4 n_q; 0 if n_q is 0. Jamming is not counted. */
double demq_job_params_steps(const struct demq_job_params *p, double dt);

/* The identity of a job: compact JSON with sorted keys and reals printed exactly, of the API
 * fields and the engine version; two submissions with the same canonical text are one job.
 * Caller frees. */
char *demq_job_params_canonical(const struct demq_job_params *p, const char *engine_version);
/* The key: FNV-1a 64 of the canonical text, 16 lower-case hex digits. */
void demq_job_params_key(const char *canonical, char key[DEMQ_KEY_LEN + 1]);

/* params.json (schema/job.md), with the number of cycles resolved; NULL on allocation
 * failure. */
json_t *demq_job_params_file(const struct demq_job_params *p, const char *engine_version);
/* Reads params.json into p (initialised): -EINVAL with a message naming what is missing or
 * wrong. */
int demq_job_params_from_file(struct demq_job_params *p, json_t *file, char *err, size_t n_err);
/* The fields `given` has set in `cli` must equal those of the job's file: -EINVAL and a
 * message "--gamma 0.05 conflicts with the job's gamma = 0.02" for the first that differs. */
int demq_job_params_conflict(const struct demq_job_params *file, const struct demq_job_params *cli,
                             char *err, size_t n_err);

/* ---- cycle lists ------------------------------------------------------------------------ */

/* "10,100-102": cycles and inclusive ranges a-b (a <= b, at most DEMQ_CYCLES_MAX apart),
 * separated by single commas; the result is sorted with each cycle once. -EINVAL with a
 * message for anything else ("", "5-3", "1--2", ",,", "7,"). Caller frees *out. */
int demq_cycles_parse(const char *text, uint64_t **out, size_t *n_out, char *err, size_t n_err);

/* ---- numbers ---------------------------------------------------------------------------- */

/* The whole text is a finite decimal number (strtod syntax, no trailing junk, not NaN, not
 * infinite): 0, or -EINVAL (no number at all) / -EDOM (NaN, infinite or overflowing). */
int demq_parse_real(const char *text, double *out);
/* The whole text is a non-negative decimal integer that fits in 64 bits: 0 or -EINVAL. */
int demq_parse_u64(const char *text, uint64_t *out);
/* A sweep or job name: 1-100 characters of [A-Za-z0-9._-], not "." or "..". */
int demq_is_valid_name(const char *s);

/* ---- the progress record (schema/job.md) ------------------------------------------------ */

/* A worker's progress lines arrive on this descriptor (the daemon's pipe), and the same object
 * replaces DIR/progress. */
#define DEMQ_PROGRESS_FD 3
#define DEMQ_PROGRESS_STARTING "starting"         /* before jamming or loading the packing */
#define DEMQ_PROGRESS_JAMMING "jamming"           /* making the packing from the seed */
#define DEMQ_PROGRESS_RUNNING "running"           /* shearing */
#define DEMQ_PROGRESS_CHECKPOINTED "checkpointed" /* exiting with status 75 */
#define DEMQ_PROGRESS_FINISHED "finished"

struct demq_progress {
    const char *state;
    uint64_t cycle, cycles, step, steps_total;
    double gamma, phi, pressure, H, steps_per_s, eta_s; /* eta_s -1: no rate yet */
    double unix_time;
};
/* The record as a JSON object: state and unix_time always, the shear's fields when
 * has_shear. NULL on allocation failure. */
json_t *demq_progress_json(const struct demq_progress *p, int has_shear);

/* The record while jamming (state "jamming"): the packing fraction and contact pressure now,
 * the target, the jam's DEM steps, an estimate of the fraction of the jam done (0-1) and the
 * ETA it gives (-1: not yet known). */
struct demq_progress_jam {
    double phi, pressure, target_pressure, fraction, steps_per_s, eta_s;
    uint64_t jam_step;
    double unix_time;
};
json_t *demq_progress_jam_json(const struct demq_progress_jam *p);

/* ---- the files of a job directory (schema/job.md) --------------------------------------- */

#define DEMQ_JOB_PARAMS "params.json"
#define DEMQ_JOB_PROGRESS "progress"
#define DEMQ_JOB_RESULT "result.json"
#define DEMQ_JOB_PACKING_H5 "packing.h5"
#define DEMQ_JOB_PACKING_DATA "packing.data"
#define DEMQ_JOB_CHECKPOINTS "checkpoints"
#define DEMQ_JOB_JAM_CHECKPOINT "jam-checkpoint.h5" /* a jam in progress (removed once done) */
#define DEMQ_JOB_TRAJ "traj"
#define DEMQ_JOB_ATTEMPTS "attempts"
#define DEMQ_JOB_LOCK "lock"   /* held (fcntl F_SETLK) by the one engine running the job */
#define DEMQ_JOB_SLURM "slurm" /* the Slurm wrapper's run records (schema/slurm.md) */
#define DEMQ_JOB_ANALYSIS "analysis.h5"
#define DEMQ_JOB_ANALYSIS_CSV "analysis-cycles.csv"

/* checkpoints/ckpt-SSSSSSSSSSSS.h5, S the step (at least 12 digits) */
int demq_checkpoint_name(char *out, size_t size, uint64_t step);
/* 1 and *step if name is a checkpoint's file name (not a .tmp or .damaged one), else 0. */
int demq_checkpoint_step(const char *name, uint64_t *step);
/* The first DEMQ_CKPT_USERBLOCK bytes of a checkpoint (shear or jam): DEMQ_CKPT_MAGIC, then
 * "size S\ncrc32 C\n" (schema/checkpoint.md), and in a jam checkpoint "jam_step J\n": the
 * DEM step of the jam it holds, so that the daemon knows where an attempt resumes the jam
 * without reading HDF5. */
#define DEMQ_CKPT_USERBLOCK 512
#define DEMQ_CKPT_MAGIC "demq-checkpoint user block\n"
#define DEMQ_CKPT_JAM_STEP "jam_step"
/* 1 and *jam_step if block (n bytes, from the file's start) is a checkpoint's user block with
 * a jam_step line, else 0. */
int demq_ckpt_userblock_jam_step(const char *block, size_t n, uint64_t *jam_step);
/* attempts/N.log */
int demq_attempt_log_name(char *out, size_t size, long long attempt);

/* dir + "/" + name into out: 0, or -ENAMETOOLONG (out then holds "") instead of truncating. */
int demq_path_join(char *out, size_t size, const char *dir, const char *name);

#endif
