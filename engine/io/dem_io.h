/* dem_io.h - libdemq-io, the engine's files: trajectories (H5MD segments, written and read
 * back), packing files (HDF5), LAMMPS data files, and the one way a file is made durable.
 * Layouts in schema/. The HDF5 helpers the upper layers share are in dem_h5.h (not included
 * here: it needs hdf5.h). */
#ifndef DEM_IO_H
#define DEM_IO_H

#include <stdio.h>

#include "dem_core.h"
#include "dem_protocol.h"

/* ---- trajectories: H5MD 1.1 segment files (traj.c; layout in schema/trajectory.md) ----- */

/* The scalars recorded with each frame. */
struct dem_frame {
    uint64_t step, cycle;
    double time, gamma, L, H;
    double phi, pressure, pressure_mean, sigma_xy, z, rattler_fraction, dx2;
    /* the pressure band of the cycle the frame ends: min, 5th and 95th percentiles, max over
     * its steps (NaN for a frame that ends no cycle; a trajectory written before 0.3.0 reads
     * them as NaN) */
    double pressure_min, pressure_p05, pressure_p95, pressure_max;
};

/* Frames are kept in memory and written out as whole, never-reopened segment files of
 * per_segment frames: DIR/PREFIX-FFFFFF.h5, FFFFFF the index of its first frame (or, with
 * per_segment = 0, one file DIR/PREFIX.h5 on dem_traj_flush). A segment is written to a
 * temporary name, fsync'ed and renamed, so a file with a final name is always complete. */
struct dem_traj {
    char dir[2048], prefix[64];
    size_t n, per_segment;
    double *radius;
    int64_t *id;
    uint8_t *boundary;
    size_t n_params;
    const char *const *param_names; /* the run's parameters, written as attributes */
    const double *param_values;
    uint64_t n_committed; /* frames in segment files */
    size_t n_pending, cap;
    double *pos; /* pending positions, n_pending x n x 2 */
    struct dem_frame *frames;
    char errmsg[512];
};
int dem_traj_open(struct dem_traj *t, const char *dir, const char *prefix,
                  const struct dem_system *s, size_t per_segment);
/* Adds a frame of s (positions unwrapped); writes a segment when per_segment are pending. */
int dem_traj_add(struct dem_traj *t, const struct dem_system *s, const struct dem_frame *f);
/* Replaces the pending frames by m given ones (positions m x n x 2): what a checkpoint saved. */
int dem_traj_set_pending(struct dem_traj *t, const double *pos, const struct dem_frame *frames,
                         size_t m);
/* Writes the pending frames as a segment (nothing if none are pending). */
int dem_traj_flush(struct dem_traj *t);
void dem_traj_release(struct dem_traj *t);

/* Reading a trajectory back (trajread.c), one frame at a time: a series of segment files
 * DIR/PREFIX-DIGITS.h5 in name order (files ending in .tmp, unfinished writes, are ignored) or
 * one file. Opening checks every file (format, the same disks, contiguous frames); a frame is
 * then read on demand, one segment open at a time. */
#define DEM_TRAJ_N_PARAMS 17
/* The /parameters attributes of schema/trajectory.md (traj.c), in this order in param[] (NaN
 * if absent) and in what the job writes */
extern const char *const dem_traj_param_names[DEM_TRAJ_N_PARAMS];
enum {
    DEM_TRAJ_MU,
    DEM_TRAJ_GAMMA,
    DEM_TRAJ_SEED,
    DEM_TRAJ_N,
    DEM_TRAJ_PRESSURE,
    DEM_TRAJ_INERTIAL,
    DEM_TRAJ_CYCLES,
    DEM_TRAJ_L,
    DEM_TRAJ_H0,
    DEM_TRAJ_DT,
    DEM_TRAJ_N_QUARTER,
    DEM_TRAJ_DGAMMA,
    DEM_TRAJ_BAROSTAT,
    DEM_TRAJ_LAYER,
    DEM_TRAJ_N_BOUNDARY,
    DEM_TRAJ_XC,
    DEM_TRAJ_YC
};

struct dem_h5;
struct dem_trajread_seg;
struct dem_trajread {
    size_t n;          /* disks */
    double *radius;    /* n */
    uint8_t *boundary; /* n: 1 for driven boundary disks */
    double param[DEM_TRAJ_N_PARAMS];
    uint64_t n_frames; /* in the whole series */
    int is_missing;    /* the open failed because there is no such directory or file */
    /* private */
    char dir[2048], path[2200];
    size_t n_segs, cur;
    struct dem_trajread_seg *segs;
    struct dem_h5 *h5;        /* the open segment */
    struct dem_frame *frames; /* its scalars */
    size_t cap_frames;
    char errmsg[512];
};
int dem_trajread_open(struct dem_trajread *r, const char *dir, const char *prefix);
int dem_trajread_open_file(struct dem_trajread *r, const char *path);
/* Frame t (0 .. n_frames - 1): positions into pos (n x 2, may be NULL), scalars into f (may
 * be NULL). Sequential access reads each segment's scalars once. */
int dem_trajread_frame(struct dem_trajread *r, uint64_t t, double *pos, struct dem_frame *f);
void dem_trajread_close(struct dem_trajread *r);

/* ---- packing files (HDF5; layout in schema/packing.md) ------------------------------- */

struct dem_packing_info {
    int has_jam; /* made by dem_jam: jam and result describe how */
    struct dem_jam_params jam;
    struct dem_jam_result result;
    struct dem_law law; /* the law the state was made or last integrated with */
};
/* Writes the state (particles, box, touching pairs with their springs), its observables and
 * info atomically. */
int dem_packing_write(struct dem_system *s, const char *path, const struct dem_packing_info *info);
/* Reads a packing into an initialised-by-this-call system (not set up) and its contact history
 * (release it with dem_history_release); info may be NULL. */
int dem_packing_read(struct dem_system *s, const char *path, struct dem_history *h,
                     struct dem_packing_info *info);
/* A configuration of either kind, by its first bytes: a packing file (HDF5, with its contact
 * history) or a LAMMPS data file (no history) into an initialised-by-this-call system (not
 * set up). DEM_EIO if the file cannot be opened, DEM_EFORMAT if it is malformed; the message
 * on s->errmsg names the file. */
int dem_packing_load(struct dem_system *s, const char *path, struct dem_history *h);
/* 1 if the file starts with the HDF5 signature, 0 if not (or empty), negative if it cannot be
 * read or is not a regular file (errno says why; file.c). */
int dem_file_is_hdf5(const char *path);

/* ---- LAMMPS data files (atom_style sphere, 2D) -------------------------------------- */

/* Reads a LAMMPS data file into an initialised-by-this-call system (positions, radii from the
 * diameter column, velocities and spins from an optional Velocities section, image flags,
 * ids and types). Masses come from the model, whatever the density column says. Errors name
 * the file and line. */
int dem_lammps_read(struct dem_system *s, const char *path);
/* Writes the state as a data file LAMMPS reads back, atomically (tmp, fsync, rename). */
int dem_lammps_write(struct dem_system *s, const char *path);

/* ---- files --------------------------------------------------------------------------- */

/* Write-new-then-rename: fsync the file, rename over path, fsync the directory. */
int dem_file_commit(FILE *tmp_fp, const char *tmp_path, const char *path, char *errmsg,
                    size_t errmsg_size);
/* The same for a file already written and closed by another library (HDF5). */
int dem_file_commit_path(const char *tmp_path, const char *path, char *errmsg, size_t size);
/* The same with the failure points FAULT.rename and FAULT.dirsync (the file's own FAULT.write,
 * .fsync and .close are where it was written: dem_h5 with .fault set). */
int dem_file_commit_named(const char *tmp_path, const char *path, const char *fault, char *errmsg,
                          size_t size);
/* The failure point PREFIX.WHAT ("ckpt.fsync") of a fault build (schema/contract/fault.h): 0,
 * or the errno a test asked it to fail with (or it does not return: crash). 0, and no code at
 * all, in other builds; prefix NULL: no point. */
int dem_file_fault(const char *prefix, const char *what);

/* What writing an output at path means: DEM_FILE_REPLACE (missing or a regular file: written
 * as X.tmp and renamed over it), DEM_FILE_STREAM (a character device or a FIFO, such as
 * /dev/stdout or a pipe: written in place, never replaced), or DEM_EIO with a message (a
 * directory, a block device, a socket: never written). */
enum { DEM_FILE_REPLACE = 0, DEM_FILE_STREAM = 1 };
int dem_file_output_kind(const char *path, char *errmsg, size_t size);
/* The start of writing the state of s to path (a packing or a LAMMPS data file): tmp =
 * "PATH.tmp" (tmp_size bytes), the state checked (dem_system_check_state: no non-finite or
 * out-of-box value is written), and the output's kind as dem_file_output_kind gives it. The
 * kind, or a negative status with the message in s->errmsg. */
int dem_file_begin_state_write(struct dem_system *s, const char *path, char *tmp, size_t tmp_size);
/* Opens a DEM_FILE_STREAM output for writing in place: a descriptor, or DEM_EIO with a message
 * (a FIFO no process reads is refused at once, not waited on). */
int dem_file_open_stream(const char *path, char *errmsg, size_t size);
/* fflush and fclose of a stream output, checked: DEM_OK or DEM_EIO with a message. */
int dem_file_close_stream(FILE *fp, const char *path, char *errmsg, size_t size);
/* Opens an input: a descriptor, only for a regular file with data. Never blocks (a FIFO is
 * refused, not waited on). DEM_EIO with a message if it cannot be opened or is not a regular
 * file (a FIFO, a device, a directory), DEM_EFORMAT if it is empty (as /proc's files say they
 * are: /proc/self/mem). dem_file_check_input: the same, closed again. */
int dem_file_open_input(const char *path, char *errmsg, size_t size);
int dem_file_check_input(const char *path, char *errmsg, size_t size);
/* A file name made by printf ("%s.tmp", path): DEM_OK, or DEM_EINVAL (out "") if it does not
 * fit in size bytes; a path is never silently cut short. */
int dem_file_name(char *out, size_t size, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#endif
