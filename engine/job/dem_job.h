/* dem_job.h - libdemq-job: one cyclic-shear job in its job directory (schema/job.md) as a
 * library. Open it (params.json: written for a new job, checked against for an existing one),
 * start it (resume from the newest valid checkpoint, or make the packing and the cell), step it
 * (N steps or a cycle: frames, progress and checkpoints as they fall due), checkpoint it and
 * finish it (result.json). demq-engine run is these calls behind options and exit codes; the
 * daemon never links this. The parameters are the contract's (schema/contract/contract.h).
 *
 *     dem_job_open -> dem_job_start -> dem_job_step / dem_job_cycle ... -> dem_job_finish
 *                                  \-> dem_job_suspend (checkpointed: resume with dem_job_open)
 *
 * Errors are DEM_E* codes with the message in errmsg: DEM_EINVAL or DEM_EFORMAT bad or
 * conflicting parameters or input, DEM_ENOINPUT the packing is missing, anything else an
 * internal or I/O error (the previous checkpoint is then intact), DEM_ELOCKED another engine
 * holds the job directory. Never prints, never exits. */
#ifndef DEM_JOB_H
#define DEM_JOB_H

#include <jansson.h>
#include <signal.h>

#include "contract.h"
#include "dem_io.h"
#include "dem_protocol.h"
#include "joblock.h"

/* How a job runs; nothing here changes any result. */
struct dem_job_opts {
    int progress_fd;                  /* progress records as JSON lines here too (-1: none) */
    double progress_interval_s;       /* between progress records (2) */
    uint64_t checkpoint_every_cycles; /* checkpoint every K cycles (1), but not sooner than ... */
    double checkpoint_min_wall_s;     /* ... this much work after the last one (30; 0: off) */
    double checkpoint_wall_s;         /* and at least every this much work (600) */
    int threads;                      /* dem_system.n_threads (1) */
    volatile sig_atomic_t *stop;      /* dem_job_step returns at the next step once *stop;
                                       * dem_job_start, while jamming, checkpoints the jam and
                                       * returns with is_suspended */
    uint64_t jam_stop_after;          /* tests: the same once jamming has run this many DEM
                                       * steps (0: never) */
    void (*note)(const char *msg);    /* what the job has to say (resumed from, skipped a
                                       * damaged checkpoint...); NULL: nothing */
};
void dem_job_opts_defaults(struct dem_job_opts *o);

struct dem_job {
    char *dir;                /* the job directory */
    struct demq_job_params p; /* the job's parameters (params.json) */
    uint64_t cycles;          /* the run's length in cycles (p.cycles, or from the strain) */
    struct dem_job_opts o;
    json_t *params_json;     /* params.json as written: every checkpoint records it */
    int is_existing;         /* params.json was there: the job existed before this process */
    int is_finished;         /* result.json is there: the job is done, nothing is rewritten */
    struct dem_joblock lock; /* DIR/lock, held from open to release (joblock.c) */
    int is_suspended;        /* dem_job_start was stopped while jamming: the jam is checkpointed
                              * (DIR/jam-checkpoint.h5), the progress record says 'checkpointed';
                              * release the job, resume it with dem_job_open + dem_job_start */
    uint64_t jam_steps;      /* the jam's DEM steps when it was suspended */

    /* the state: with the system's and the cell's, what a checkpoint holds (ckpt.c) */
    struct dem_system s;
    struct dem_history hist; /* the packing's springs, until the system is set up */
    struct dem_shear sh;
    struct dem_traj strobe, hires; /* one frame per cycle; the current hires cycle */
    int is_hires_open;
    size_t hires_next; /* index into p.hires of the next high-resolution cycle */
    uint64_t hires_stride;
    double *prev_x;     /* unwrapped x at the last stroboscopic frame (for Dx2) */
    double p_sum;       /* pressure summed over the steps of the current cycle ... */
    uint64_t p_count;   /* ... and their number */
    double last_p_mean; /* cycle-mean pressure of the last completed cycle */
    double traj_param[DEM_TRAJ_N_PARAMS]; /* the trajectory's /parameters */

    /* this process's share (result.json) and clocks */
    double wall_start, t_loop, t_steps, t_last_progress, t_checkpoint;
    uint64_t step_loop, step_last_progress;
    double rate; /* steps per second over the last progress interval */
    uint64_t n_checkpoints, checkpoint_bytes;
    double checkpoint_s;
    char errmsg[768];
};

/* 1 if dir holds a job (params.json), else 0. */
int dem_job_exists(const char *dir);
/* Opens the job in dir: an existing job's params.json, with which the fields `given` has set
 * must agree (contract: demq_job_params_conflict); or, for a new job, `given` (its packing's
 * size read first), checked and written as params.json. Before anything is written the job
 * directory's lock is taken (DEM_ELOCKED: another engine has it) and the directory's engine
 * version checked (DEM_EINVAL: another version started it; jobversion.c). Nothing is written
 * for a finished job (is_finished) or on error. o NULL: defaults. Release j in every case. */
int dem_job_open(struct dem_job *j, const char *dir, const struct demq_job_params *given,
                 const struct dem_job_opts *o);
/* Resumes from the newest checkpoint that verifies (skipping and setting aside damaged ones),
 * or starts over: the packing (jammed from the seed, or a copy of p.packing, kept as
 * DIR/packing.*), the cell, frame 0, and a first checkpoint. Jamming resumes from
 * DIR/jam-checkpoint.h5 if there is one, and a stop during it (o.stop, o.jam_stop_after)
 * checkpoints the jam and returns 0 with is_suspended set. */
int dem_job_start(struct dem_job *j);
/* Up to n_steps steps of the protocol, fewer if the job ends or *o.stop is set: frames at each
 * cycle's end, hires frames, progress records and checkpoints as they fall due. */
int dem_job_step(struct dem_job *j, uint64_t n_steps);
/* The rest of the current cycle (unless stopped). */
int dem_job_cycle(struct dem_job *j);
/* 1 once every cycle of the job has run. */
int dem_job_is_done(const struct dem_job *j);
/* The whole state, atomically, as DIR/checkpoints/ckpt-S.h5 (the newest two are kept). */
int dem_job_checkpoint(struct dem_job *j);
/* A checkpoint and the progress record 'checkpointed': the job stops here, to be resumed. */
int dem_job_suspend(struct dem_job *j);
/* After the last cycle: the pending frames, a final checkpoint, DIR/result.json and the
 * progress record 'finished'. *result (may be NULL) gets result.json's object (caller frees). */
int dem_job_finish(struct dem_job *j, json_t **result);
void dem_job_release(struct dem_job *j);

#endif
