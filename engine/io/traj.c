/* traj.c - trajectories as H5MD 1.1 files (schema/trajectory.md), written in segments.
 *
 * A long run appends a frame per cycle for up to 1e4 cycles and may be killed at any moment.
 * An HDF5 file that is being extended when the process dies can be left unreadable, so no file
 * is ever extended: frames wait in memory (and, for a resumable run, in its checkpoint) and go
 * out as a whole segment file, written under a temporary name, fsync'ed and renamed. A file
 * with a final name is complete; a reader concatenates the segments in name order. Each
 * segment is a self-contained H5MD file whose arrays h5py reads as plain arrays.
 */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem_h5.h"
#include "dem_io.h"

#define TRAJ_FORMAT "demq-trajectory"
#define TRAJ_VERSION 1

const char *const dem_traj_param_names[DEM_TRAJ_N_PARAMS] = {
    "mu",         "gamma", "seed", "n",         "pressure", "inertial_number", "cycles",
    "L",          "H0",    "dt",   "n_quarter", "dgamma",   "barostat_time",   "layer",
    "n_boundary", "xc",    "yc"};

void dem_traj_release(struct dem_traj *t)
{
    free(t->radius);
    free(t->id);
    free(t->boundary);
    free(t->pos);
    free(t->frames);
    t->radius = NULL;
    t->id = NULL;
    t->boundary = NULL;
    t->pos = NULL;
    t->frames = NULL;
    t->n_pending = t->cap = 0;
}

int dem_traj_open(struct dem_traj *t, const char *dir, const char *prefix,
                  const struct dem_system *s, size_t per_segment)
{
    memset(t, 0, sizeof *t);
    if (snprintf(t->dir, sizeof t->dir, "%s", dir) >= (int)sizeof t->dir ||
        snprintf(t->prefix, sizeof t->prefix, "%s", prefix) >= (int)sizeof t->prefix) {
        snprintf(t->errmsg, sizeof t->errmsg, "trajectory path too long");
        return DEM_EINVAL;
    }
    const size_t n = s->n;
    t->n = n;
    t->per_segment = per_segment;
    t->radius = malloc((n + 1) * sizeof *t->radius);
    t->id = malloc((n + 1) * sizeof *t->id);
    t->boundary = malloc(n + 1);
    if (!t->radius || !t->id || !t->boundary) {
        dem_traj_release(t);
        snprintf(t->errmsg, sizeof t->errmsg, "out of memory");
        return DEM_ENOMEM;
    }
    memcpy(t->radius, s->r, n * sizeof *t->radius);
    memcpy(t->id, s->id, n * sizeof *t->id);
    memcpy(t->boundary, s->is_driven, n);
    return DEM_OK;
}

static int reserve(struct dem_traj *t, size_t need)
{
    if (need <= t->cap)
        return DEM_OK;
    size_t cap = t->cap ? 2 * t->cap : 4;
    while (cap < need)
        cap *= 2;
    double *pos = realloc(t->pos, cap * t->n * 2 * sizeof *pos);
    if (!pos)
        return DEM_ENOMEM;
    t->pos = pos;
    struct dem_frame *fr = realloc(t->frames, cap * sizeof *fr);
    if (!fr)
        return DEM_ENOMEM;
    t->frames = fr;
    t->cap = cap;
    return DEM_OK;
}

int dem_traj_add(struct dem_traj *t, const struct dem_system *s, const struct dem_frame *f)
{
    if (s->n != t->n) {
        snprintf(t->errmsg, sizeof t->errmsg, "frame of %zu disks in a trajectory of %zu", s->n,
                 t->n);
        return DEM_EINVAL;
    }
    if (reserve(t, t->n_pending + 1)) {
        snprintf(t->errmsg, sizeof t->errmsg, "out of memory for trajectory frames");
        return DEM_ENOMEM;
    }
    double *p = t->pos + t->n_pending * t->n * 2;
    for (size_t i = 0; i < t->n; i++) {
        p[2 * i] = s->x[i] + (double)s->ix[i] * s->box.lx;
        p[2 * i + 1] = s->y[i] + (double)s->iy[i] * s->box.ly;
    }
    t->frames[t->n_pending++] = *f;
    if (t->per_segment && t->n_pending >= t->per_segment)
        return dem_traj_flush(t);
    return DEM_OK;
}

int dem_traj_set_pending(struct dem_traj *t, const double *pos, const struct dem_frame *frames,
                         size_t m)
{
    t->n_pending = 0;
    if (m == 0)
        return DEM_OK;
    if (reserve(t, m)) {
        snprintf(t->errmsg, sizeof t->errmsg, "out of memory for trajectory frames");
        return DEM_ENOMEM;
    }
    memcpy(t->pos, pos, m * t->n * 2 * sizeof *t->pos);
    memcpy(t->frames, frames, m * sizeof *t->frames);
    t->n_pending = m;
    return DEM_OK;
}

/* One time-dependent H5MD element: group with step, time and value (rows = frames). */
static void element(struct dem_h5 *h, const char *group, hid_t type, int rank, const size_t *shape,
                    const void *value, const int64_t *step, const double *time)
{
    char name[256];
    dem_h5_group(h, group);
    snprintf(name, sizeof name, "%s/step", group);
    dem_h5_write(h, name, H5T_NATIVE_INT64, shape[0], 0, step);
    snprintf(name, sizeof name, "%s/time", group);
    dem_h5_write(h, name, H5T_NATIVE_DOUBLE, shape[0], 0, time);
    snprintf(name, sizeof name, "%s/value", group);
    dem_h5_write_nd(h, name, type, rank, shape, value);
}

/* A scalar observable: offset of the field in struct dem_frame. */
struct scalar {
    const char *name;
    size_t offset;
};
static const struct scalar scalars[] = {
    {"gamma", offsetof(struct dem_frame, gamma)},
    {"H", offsetof(struct dem_frame, H)},
    {"phi", offsetof(struct dem_frame, phi)},
    {"pressure", offsetof(struct dem_frame, pressure)},
    {"pressure_cycle_mean", offsetof(struct dem_frame, pressure_mean)},
    {"sigma_xy", offsetof(struct dem_frame, sigma_xy)},
    {"z", offsetof(struct dem_frame, z)},
    {"rattler_fraction", offsetof(struct dem_frame, rattler_fraction)},
    {"dx2", offsetof(struct dem_frame, dx2)},
    {"pressure_cycle_min", offsetof(struct dem_frame, pressure_min)},
    {"pressure_cycle_p05", offsetof(struct dem_frame, pressure_p05)},
    {"pressure_cycle_p95", offsetof(struct dem_frame, pressure_p95)},
    {"pressure_cycle_max", offsetof(struct dem_frame, pressure_max)},
};

static int write_segment(struct dem_traj *t, const char *path)
{
    const size_t nf = t->n_pending, n = t->n;
    struct dem_h5 h;
    int rc = dem_h5_create(&h, path, t->errmsg, sizeof t->errmsg);
    if (rc)
        return rc;
    h.fault = "traj"; /* failure points traj.write, .fsync, .close (fault builds) */
    int64_t *step = malloc((nf + 1) * sizeof *step);
    int64_t *cycle = malloc((nf + 1) * sizeof *cycle);
    double *time = malloc((nf + 1) * sizeof *time);
    double *col = malloc((nf + 1) * sizeof *col);
    double *edges = malloc((nf + 1) * 4 * sizeof *edges);
    if (!step || !cycle || !time || !col || !edges) {
        snprintf(t->errmsg, sizeof t->errmsg, "out of memory");
        rc = DEM_ENOMEM;
        goto out;
    }
    for (size_t k = 0; k < nf; k++) {
        const struct dem_frame *f = &t->frames[k];
        step[k] = (int64_t)f->step;
        cycle[k] = (int64_t)f->cycle;
        time[k] = f->time;
        /* H5MD box edge vectors as rows: a = (L, 0), b = (gamma H, H) */
        edges[4 * k + 0] = f->L;
        edges[4 * k + 1] = 0.0;
        edges[4 * k + 2] = f->gamma * f->H;
        edges[4 * k + 3] = f->H;
    }

    const int32_t version[2] = {1, 1};
    dem_h5_group(&h, "/h5md");
    dem_h5_attr_ints(&h, "/h5md", "version", version, 2);
    dem_h5_group(&h, "/h5md/author");
    dem_h5_attr_string(&h, "/h5md/author", "name", "demq");
    dem_h5_group(&h, "/h5md/creator");
    dem_h5_attr_string(&h, "/h5md/creator", "name", "demq-engine");
    dem_h5_attr_string(&h, "/h5md/creator", "version", DEM_VERSION);

    dem_h5_group(&h, "/particles");
    dem_h5_group(&h, "/particles/all");
    dem_h5_group(&h, "/particles/all/box");
    const int32_t dim = 2;
    const char *const boundary[2] = {"none", "none"};
    dem_h5_attr_ints(&h, "/particles/all/box", "dimension", &dim, 1);
    dem_h5_attr_strings(&h, "/particles/all/box", "boundary", boundary, 2);
    const size_t eshape[3] = {nf, 2, 2};
    element(&h, "/particles/all/box/edges", H5T_NATIVE_DOUBLE, 3, eshape, edges, step, time);
    const size_t pshape[3] = {nf, n, 2};
    element(&h, "/particles/all/position", H5T_NATIVE_DOUBLE, 3, pshape, t->pos, step, time);
    dem_h5_write(&h, "/particles/all/radius", H5T_NATIVE_DOUBLE, n, 0, t->radius);
    dem_h5_write(&h, "/particles/all/id", H5T_NATIVE_INT64, n, 0, t->id);
    dem_h5_write(&h, "/particles/all/boundary", H5T_NATIVE_UINT8, n, 0, t->boundary);

    dem_h5_group(&h, "/observables");
    const size_t sshape[1] = {nf};
    element(&h, "/observables/cycle", H5T_NATIVE_INT64, 1, sshape, cycle, step, time);
    for (size_t q = 0; q < sizeof scalars / sizeof scalars[0]; q++) {
        char name[128];
        for (size_t k = 0; k < nf; k++)
            memcpy(&col[k], (const char *)&t->frames[k] + scalars[q].offset, sizeof(double));
        snprintf(name, sizeof name, "/observables/%s", scalars[q].name);
        element(&h, name, H5T_NATIVE_DOUBLE, 1, sshape, col, step, time);
    }

    dem_h5_group(&h, "/parameters");
    for (size_t q = 0; q < t->n_params; q++)
        dem_h5_attr_double(&h, "/parameters", t->param_names[q], t->param_values[q]);
    dem_h5_group(&h, "/demq");
    dem_h5_attr_string(&h, "/demq", "format", TRAJ_FORMAT);
    dem_h5_attr_u64(&h, "/demq", "format_version", TRAJ_VERSION);
    dem_h5_attr_string(&h, "/demq", "kind", t->prefix);
    dem_h5_attr_u64(&h, "/demq", "first_frame", t->n_committed);
    dem_h5_attr_u64(&h, "/demq", "n_frames", nf);
out:
    free(step);
    free(cycle);
    free(time);
    free(col);
    free(edges);
    int rc_close = dem_h5_close(&h);
    return rc ? rc : rc_close;
}

int dem_traj_flush(struct dem_traj *t)
{
    if (t->n_pending == 0)
        return DEM_OK;
    char path[PATH_MAX], tmp[PATH_MAX];
    int rc = t->per_segment ? dem_file_name(path, sizeof path, "%s/%s-%06llu.h5", t->dir, t->prefix,
                                            (unsigned long long)t->n_committed)
                            : dem_file_name(path, sizeof path, "%s/%s.h5", t->dir, t->prefix);
    if (!rc)
        rc = dem_file_name(tmp, sizeof tmp, "%s.tmp", path);
    if (rc) {
        snprintf(t->errmsg, sizeof t->errmsg, "trajectory path too long");
        return rc;
    }
    rc = write_segment(t, tmp);
    if (!rc)
        rc = dem_file_commit_named(tmp, path, "traj", t->errmsg, sizeof t->errmsg);
    if (rc) {
        remove(tmp);
        return rc;
    }
    t->n_committed += t->n_pending;
    t->n_pending = 0;
    return DEM_OK;
}
