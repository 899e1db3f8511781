/* run.h - the state of one `demq-engine run` job, shared by the job runner (cmd_run.c) and
 * its checkpoints (ckpt.c). Private to the command-line program. */
#ifndef DEMQ_ENGINE_RUN_H
#define DEMQ_ENGINE_RUN_H

#include <jansson.h>

#include "dem.h"

/* The job's parameters: what params.json holds. */
struct job_params {
    double mu, gamma, pressure, inertial, strain, barostat_time, skin;
    uint64_t seed, n, cycles;
    uint64_t segment_frames; /* frames per trajectory segment (0: about 2 MiB of positions) */
    int has_strain;          /* cycles came from --strain */
    char packing[2048];
    uint64_t *hires;
    size_t n_hires;
};

struct run_opts {
    const char *job_dir;
    struct job_params p;
    /* which options the command line gave (the rest come from params.json or defaults) */
    int has_mu, has_gamma, has_seed, has_n, has_pressure, has_inertial, has_cycles, has_strain,
        has_packing, has_hires, has_barostat, has_segment_frames;
    int progress_fd;
    double progress_interval;
    uint64_t checkpoint_every; /* cycles between checkpoints (default 1) */
    double checkpoint_wall;    /* at most this many seconds of work between them (600) */
    double checkpoint_min_wall; /* and not sooner than this after the last one (30; 0: off) */
    uint64_t exit_after_steps; /* checkpoint and exit 75 at this step (0: never) */
    int threads;               /* dem_system.n_threads (1; no effect on any result) */
};

struct run {
    struct run_opts *o;
    char dir[2048], path[2200];
    struct dem_system s;
    struct dem_history hist;
    struct dem_shear sh;
    struct dem_traj strobe, hires;
    int hires_open;
    size_t hires_next; /* index into p.hires of the next high-resolution cycle */
    uint64_t hires_stride;
    double *prev_x; /* unwrapped x at the last stroboscopic frame */
    double p_sum;   /* pressure summed over the steps of the current cycle */
    uint64_t p_count;
    double wall_start;
    json_t *params_json;       /* params.json as written */
    int resumable;             /* the job existed before this process */
    double last_p_mean;        /* cycle-mean pressure of the last completed cycle */
    uint64_t n_checkpoints;    /* written by this process */
    double t_checkpoint;       /* when the last one was written (or the run started) */
    double checkpoint_s;       /* seconds spent writing them */
    uint64_t checkpoint_bytes; /* the last one's size */
    const char *param_names[24];
    double param_values[24];
};

/* Checkpoints (ckpt.c, schema/checkpoint.md): DIR/checkpoints/ckpt-SSSSSSSSSSSS.h5, S the
 * step. ckpt_write() saves the whole run state atomically and keeps the newest two;
 * ckpt_resume() loads the newest one that verifies (saying on stderr which ones it skipped
 * and why): 1 loaded, 0 none usable, negative on a fatal error (message printed). */
int ckpt_write(struct run *r);
/* cmd_run.c: opens the stroboscopic writer (r->strobe) of a set-up run, and the hires writer
 * of the current cycle (r->hires, without adding a frame); 0 or nonzero after a message. */
int run_open_traj(struct run *r);
int run_open_hires(struct run *r);
int ckpt_resume(struct run *r);

#endif
