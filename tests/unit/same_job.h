/* same_job.h - two jobs hold the same state, bit for bit: every array and scalar of the system
 * (the list itself excepted: a resumed job rebuilds it, and forces do not depend on when it was
 * built), every touching pair with its spring, the cell and its barostat, the strain phase and
 * counters, and the job's pending output (frames not yet in a segment, the previous frame's
 * x, the cycle's pressure sum). For test_job and test_ckpt; prints what differs. */
#ifndef DEMQ_TEST_SAME_JOB_H
#define DEMQ_TEST_SAME_JOB_H

#include <stdio.h>
#include <string.h>

#include "dem.h"

static int same_job_bytes_(const char *what, const void *a, const void *b, size_t bytes)
{
    if ((bytes == 0) || (a && b && memcmp(a, b, bytes) == 0))
        return 1;
    printf("  differs: %s\n", what);
    return 0;
}
#define SAME_(field, bytes) same_job_bytes_(#field, a->field, b->field, (bytes))
#define SAME_VALUE_(field) same_job_bytes_(#field, &a->field, &b->field, sizeof a->field)

static int same_history(const struct dem_system *a, const struct dem_system *b)
{
    struct dem_history ha, hb;
    if (dem_history_collect(a, &ha) || dem_history_collect(b, &hb))
        return 0;
    int ok = same_job_bytes_("history size", &ha.n, &hb.n, sizeof ha.n) &&
             same_job_bytes_("history pairs", ha.pair, hb.pair, 2 * ha.n * sizeof *ha.pair) &&
             same_job_bytes_("history springs", ha.spring, hb.spring, 2 * ha.n * sizeof *ha.spring);
    dem_history_release(&ha);
    dem_history_release(&hb);
    return ok;
}

static int same_particles(const struct dem_system *a, const struct dem_system *b)
{
    if (a->n != b->n)
        return same_job_bytes_("n", &a->n, &b->n, sizeof a->n);
    const size_t nd = a->n * sizeof(double), n4 = a->n * sizeof(int32_t);
    return SAME_(x, nd) & SAME_(y, nd) & SAME_(vx, nd) & SAME_(vy, nd) & SAME_(w, nd) &
           SAME_(fx, nd) & SAME_(fy, nd) & SAME_(tq, nd) & SAME_(r, nd) & SAME_(m, nd) &
           SAME_(dtfm, nd) & SAME_(dtir, nd) & SAME_(dtv, nd) & SAME_(ix, n4) & SAME_(iy, n4) &
           SAME_(id, a->n * sizeof(int64_t)) & SAME_(type, n4) & SAME_(is_driven, a->n);
}

static int same_system_state(const struct dem_system *a, const struct dem_system *b)
{
    return same_particles(a, b) & SAME_VALUE_(box) & SAME_VALUE_(law) & SAME_VALUE_(gx) &
           SAME_VALUE_(gy) & SAME_VALUE_(damping) & SAME_VALUE_(step) & SAME_VALUE_(virial) &
           SAME_VALUE_(virial_driven) & same_history(a, b);
}

static int same_shear(const struct dem_shear *a, const struct dem_shear *b)
{
    if (a->n_boundary != b->n_boundary)
        return same_job_bytes_("n_boundary", &a->n_boundary, &b->n_boundary, sizeof(size_t));
    const size_t nb = a->n_boundary;
    return SAME_VALUE_(p) & SAME_VALUE_(L) & SAME_VALUE_(H0) & SAME_VALUE_(xc) & SAME_VALUE_(yc) &
           SAME_(boundary, nb * sizeof(uint32_t)) & SAME_(bx0, nb * sizeof(double)) &
           SAME_(bY, nb * sizeof(double)) & SAME_VALUE_(mobile_area_fraction) &
           SAME_VALUE_(disk_area) & SAME_VALUE_(n_quarter) & SAME_VALUE_(dgamma) &
           SAME_VALUE_(t_acoustic) & SAME_VALUE_(t_cycle) & SAME_VALUE_(tau_p) &
           SAME_VALUE_(cycle) & SAME_VALUE_(k) & SAME_VALUE_(H) & SAME_VALUE_(hdot) &
           SAME_VALUE_(hrate_integral) & SAME_VALUE_(gamma) & SAME_VALUE_(p_mobile) &
           SAME_VALUE_(sxy_mobile);
}

static int same_pending(const struct dem_traj *a, const struct dem_traj *b)
{
    if (a->n_pending != b->n_pending || a->n_committed != b->n_committed || a->n != b->n) {
        printf("  differs: trajectory counters (pending %zu, %zu; committed %llu, %llu)\n",
               a->n_pending, b->n_pending, (unsigned long long)a->n_committed,
               (unsigned long long)b->n_committed);
        return 0;
    }
    return SAME_(pos, 2 * a->n * a->n_pending * sizeof(double)) &
           SAME_(frames, a->n_pending * sizeof(struct dem_frame)) &
           SAME_(radius, a->n * sizeof(double)) & SAME_(id, a->n * sizeof(int64_t)) &
           SAME_(boundary, a->n) & SAME_VALUE_(per_segment);
}

static int same_job(const struct dem_job *a, const struct dem_job *b)
{
    int ok = same_system_state(&a->s, &b->s) & same_shear(&a->sh, &b->sh) &
             same_pending(&a->strobe, &b->strobe) & SAME_VALUE_(is_hires_open) &
             SAME_VALUE_(hires_next) & SAME_VALUE_(hires_stride) & SAME_VALUE_(p_sum) &
             SAME_VALUE_(p_count) & SAME_VALUE_(last_p_mean) & SAME_VALUE_(cycles) &
             SAME_(prev_x, a->s.n * sizeof(double));
    if (ok && a->is_hires_open)
        ok = same_pending(&a->hires, &b->hires);
    return ok;
}

#undef SAME_
#undef SAME_VALUE_
#endif
