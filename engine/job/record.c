/* record.c - what a job records in DIR/traj/ (schema/trajectory.md): one stroboscopic frame
 * per cycle (strobe-FFFFFF.h5 segments) and every delta gamma = 0.002 of its high-resolution
 * cycles (hires-cCCCCCC.h5), with the observables of each frame. It opens the writers, makes
 * the frames and removes files the job does not have (after a resume); the writing itself is
 * io/traj.c, and when frames are written is the job's (job.c). */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "job_internal.h"

static int traj_fail(struct dem_job *j, const struct dem_traj *t)
{
    return dem_jobdir_fail(j, DEM_EIO, "trajectory: %s", t->errmsg);
}

static double unwrapped_x(const struct dem_system *s, size_t i)
{
    return s->x[i] + (double)s->ix[i] * s->box.lx;
}

/* The trajectory's /parameters, in the order of dem_traj_param_names. */
static void traj_params(struct dem_job *j)
{
    const struct demq_job_params *p = &j->p;
    const struct dem_shear *sh = &j->sh;
    const double v[DEM_TRAJ_N_PARAMS] = {[DEM_TRAJ_MU] = p->mu,
                                         [DEM_TRAJ_GAMMA] = p->gamma,
                                         [DEM_TRAJ_SEED] = (double)p->seed,
                                         [DEM_TRAJ_N] = (double)p->n,
                                         [DEM_TRAJ_PRESSURE] = p->pressure,
                                         [DEM_TRAJ_INERTIAL] = p->inertial_number,
                                         [DEM_TRAJ_CYCLES] = (double)j->cycles,
                                         [DEM_TRAJ_L] = sh->L,
                                         [DEM_TRAJ_H0] = sh->H0,
                                         [DEM_TRAJ_DT] = j->s.law.dt,
                                         [DEM_TRAJ_N_QUARTER] = (double)sh->n_quarter,
                                         [DEM_TRAJ_DGAMMA] = sh->dgamma,
                                         [DEM_TRAJ_BAROSTAT] = sh->tau_p,
                                         [DEM_TRAJ_LAYER] = sh->p.layer,
                                         [DEM_TRAJ_N_BOUNDARY] = (double)sh->n_boundary,
                                         [DEM_TRAJ_XC] = sh->xc,
                                         [DEM_TRAJ_YC] = sh->yc};
    memcpy(j->traj_param, v, sizeof v);
}

static void give_params(struct dem_job *j, struct dem_traj *t)
{
    t->n_params = DEM_TRAJ_N_PARAMS;
    t->param_names = dem_traj_param_names;
    t->param_values = j->traj_param;
}

int dem_record_open_strobe(struct dem_job *j)
{
    char traj[PATH_MAX];
    int rc = dem_jobdir_path(j, traj, j->dir, DEMQ_JOB_TRAJ);
    if (!rc)
        rc = dem_jobdir_mkdir(j, traj);
    if (rc)
        return rc;
    /* segments of about 2 MiB of positions: a bounded number of frames waits in memory (and
     * in each checkpoint); a function of N only, so a resumed run cuts the same segments */
    size_t per_segment = (size_t)(2u << 20) / (16 * j->s.n);
    per_segment = per_segment < 1 ? 1 : (per_segment > 1000 ? 1000 : per_segment);
    if (j->p.segment_frames)
        per_segment = (size_t)j->p.segment_frames;
    if (dem_traj_open(&j->strobe, traj, "strobe", &j->s, per_segment))
        return traj_fail(j, &j->strobe);
    traj_params(j);
    give_params(j, &j->strobe);
    return DEM_OK;
}

int dem_record_open_hires(struct dem_job *j)
{
    char name[64], traj[PATH_MAX];
    int rc = dem_jobdir_path(j, traj, j->dir, DEMQ_JOB_TRAJ);
    if (rc)
        return rc;
    snprintf(name, sizeof name, "hires-c%06llu", (unsigned long long)j->sh.cycle);
    if (dem_traj_open(&j->hires, traj, name, &j->s, 0))
        return traj_fail(j, &j->hires);
    give_params(j, &j->hires);
    j->is_hires_open = 1;
    return DEM_OK;
}

/* The observables of the current state as a frame; has_band: it ends a cycle, whose pressure
 * band it carries (else NaN). */
static int frame_of(const struct dem_job *j, struct dem_frame *f, double dx2, int has_band)
{
    struct dem_coordination c;
    int rc = dem_shear_coordination(&j->sh, &j->s, &c);
    if (rc)
        return rc;
    *f = (struct dem_frame){.step = j->s.step,
                            .cycle = j->sh.cycle,
                            .time = (double)j->s.step * j->s.law.dt,
                            .gamma = j->sh.gamma,
                            .L = j->sh.L,
                            .H = j->sh.H,
                            .phi = dem_shear_phi(&j->sh),
                            .pressure = j->sh.p_mobile,
                            .pressure_mean =
                                j->p_count ? j->p_sum / (double)j->p_count : j->sh.p_mobile,
                            .sigma_xy = j->sh.sxy_mobile,
                            .z = c.z,
                            .rattler_fraction = c.rattler_fraction,
                            .dx2 = dx2};
    const struct dem_shear_band *b = &j->sh.band_cycle;
    const double P = j->sh.p.pressure;
    const int ok = has_band && b->n > 0;
    f->pressure_min = ok ? b->min : NAN;
    f->pressure_p05 = ok ? dem_shear_band_quantile(b, 0.05, P) : NAN;
    f->pressure_p95 = ok ? dem_shear_band_quantile(b, 0.95, P) : NAN;
    f->pressure_max = ok ? b->max : NAN;
    return DEM_OK;
}

/* Dx2(1) of the mobile disks since the last stroboscopic frame; remembers this one. */
static double one_cycle_dx2(struct dem_job *j)
{
    double sum = 0.0;
    size_t count = 0;
    for (size_t i = 0; i < j->s.n; i++) {
        const double x = unwrapped_x(&j->s, i);
        if (!j->s.is_driven[i]) {
            const double d = x - j->prev_x[i];
            sum += d * d;
            count++;
        }
        j->prev_x[i] = x;
    }
    return count ? sum / (double)count : 0.0;
}

int dem_record_strobe_frame(struct dem_job *j)
{
    const int is_start = j->prev_x == NULL;
    if (is_start) {
        j->prev_x = malloc((j->s.n + 1) * sizeof *j->prev_x);
        if (!j->prev_x)
            return dem_jobdir_fail(j, DEM_ENOMEM, "out of memory");
        for (size_t i = 0; i < j->s.n; i++)
            j->prev_x[i] = unwrapped_x(&j->s, i);
    }
    struct dem_frame f;
    if (frame_of(j, &f, is_start ? NAN : one_cycle_dx2(j), !is_start) ||
        dem_traj_add(&j->strobe, &j->s, &f))
        return traj_fail(j, &j->strobe);
    if (!is_start)
        j->last_p_mean = f.pressure_mean;
    return DEM_OK;
}

int dem_record_hires_due(const struct dem_job *j, uint64_t k)
{
    return k % j->hires_stride == 0 || k % j->sh.n_quarter == 0;
}

int dem_record_hires_frame(struct dem_job *j)
{
    struct dem_frame f;
    int rc = frame_of(j, &f, NAN, 0);
    if (rc)
        return dem_jobdir_fail(j, rc == DEM_ENOMEM ? rc : DEM_EFAIL, "hires frame: %s",
                               dem_strerror(rc));
    return dem_traj_add(&j->hires, &j->s, &f) ? traj_fail(j, &j->hires) : DEM_OK;
}

/* Whether a file of traj/ goes: one of ours, and an unfinished write or beyond the bound. */
static int is_beyond(const char *nm, uint64_t first_frame, uint64_t cycle)
{
    const size_t len = strlen(nm);
    const int is_tmp = len > 4 && strcmp(nm + len - 4, ".tmp") == 0;
    unsigned long long v;
    if (strncmp(nm, "strobe-", 7) == 0)
        return is_tmp || sscanf(nm + 7, "%llu", &v) != 1 || v >= first_frame;
    if (strncmp(nm, "hires-c", 7) == 0)
        return is_tmp || sscanf(nm + 7, "%llu", &v) != 1 || v >= cycle;
    return 0;
}

int dem_record_clean(struct dem_job *j, uint64_t first_frame, uint64_t cycle)
{
    char traj[PATH_MAX], path[PATH_MAX];
    int rc = dem_jobdir_path(j, traj, j->dir, DEMQ_JOB_TRAJ);
    if (rc)
        return rc;
    DIR *d = opendir(traj);
    if (!d)
        return errno == ENOENT
                   ? DEM_OK
                   : dem_jobdir_fail(j, DEM_EIO, "cannot clean '%s': %s", traj, strerror(errno));
    struct dirent *e;
    while (!rc && (e = readdir(d)) != NULL) {
        if (!is_beyond(e->d_name, first_frame, cycle))
            continue;
        rc = dem_jobdir_path(j, path, traj, e->d_name);
        if (!rc && unlink(path) != 0)
            rc = dem_jobdir_fail(j, DEM_EIO, "cannot clean '%s': %s", traj, strerror(errno));
    }
    closedir(d);
    return rc;
}
