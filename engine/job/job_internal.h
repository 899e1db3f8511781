/* job_internal.h - internal to libdemq-job: what the job (job.c), its trajectory files
 * (record.c) and its checkpoints (ckpt.c) call of each other. The calls run one way, job.c ->
 * ckpt.c -> record.c, so no two files depend on each other. */
#ifndef DEM_JOB_INTERNAL_H
#define DEM_JOB_INTERNAL_H

#include <limits.h>

#include "dem_job.h"

/* jobdir.c: dir/name into out (PATH_MAX bytes): 0, or DEM_EINVAL with "path too long" in
 * j->errmsg, never a truncated path. */
int dem_jobdir_path(struct dem_job *j, char *out, const char *dir, const char *name);
/* The directory path, made if missing: 0 or DEM_EIO. */
int dem_jobdir_mkdir(struct dem_job *j, const char *path);
/* The message into j->errmsg; returns code. */
int dem_jobdir_fail(struct dem_job *j, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* The message to j->o.note, if any. */
void dem_jobdir_note(const struct dem_job *j, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* record.c: the job's trajectory, DIR/traj/ (schema/trajectory.md) */
/* Opens the stroboscopic writer j->strobe of a set-up job (segments of about 2 MiB of
 * positions, or p.segment_frames), with the trajectory's parameters. */
int dem_record_open_strobe(struct dem_job *j);
/* Opens the writer of the current cycle's high-resolution file (no frame added). */
int dem_record_open_hires(struct dem_job *j);
/* Adds the current state as a frame: to the stroboscopic trajectory at a cycle's end (with its
 * Dx2 since the last one), or to the open high-resolution file. */
int dem_record_strobe_frame(struct dem_job *j);
int dem_record_hires_frame(struct dem_job *j);
/* 1 if step k into a high-resolution cycle is recorded (every delta gamma = 0.002 and the
 * turning points). */
int dem_record_hires_due(const struct dem_job *j, uint64_t k);
/* Removes what the job does not (yet) have: stroboscopic segments from first_frame on,
 * high-resolution cycles from `cycle` on, and every .tmp (an unfinished write). */
int dem_record_clean(struct dem_job *j, uint64_t first_frame, uint64_t cycle);

/* ckpt.c: checkpoints, DIR/checkpoints/ (schema/checkpoint.md) */
int dem_ckpt_write(struct dem_job *j);
/* 1 loaded (the newest that verifies), 0 none usable, negative on a fatal error. */
int dem_ckpt_resume(struct dem_job *j);
/* The jam in progress, atomically, as DIR/jam-checkpoint.h5 (DEMQ_JOB_JAM_CHECKPOINT). */
int dem_ckpt_jam_write(struct dem_job *j, struct dem_jam *jam);
/* jam gets p and, if DIR holds a jamming checkpoint of this job that verifies, its state: 1
 * loaded, 0 none usable (a damaged one is set aside as .damaged and noted), negative on a
 * fatal error. Release jam in every case. */
int dem_ckpt_jam_resume(struct dem_job *j, struct dem_jam *jam, const struct dem_jam_params *p);
/* Removes the jamming checkpoint (the packing is written). */
void dem_ckpt_jam_remove(struct dem_job *j);

#endif
