/* pair_geom.h - what the two-disk collision tests (test_collision, test_oblique) measure of
 * disks 0 and 1 after each step: normal, overlap, relative normal and tangential velocity, the
 * contact slip velocity of MODEL.md section 2 and the force on disk 0 in that frame. */
#ifndef DEMQ_TEST_PAIR_GEOM_H
#define DEMQ_TEST_PAIR_GEOM_H

#include <math.h>
#include <stdio.h>

#include "dem.h"

struct geom {
    double nx, ny;  /* unit normal from disk 1 to disk 0 */
    double overlap; /* R_0 + R_1 - r */
    double vn;      /* (v_0 - v_1) . n */
    double vt;      /* (v_0 - v_1) . t, t = (-n_y, n_x), centre velocities */
    double vc;      /* contact slip velocity vtr . t */
    double fn;      /* F_0 . n, positive = repulsive */
    double ft;      /* F_0 . t */
};

/* One step; a failure (DEM_ENOMEM from a list rebuild) is reported and ends the run. */
static inline int step(struct dem_system *s)
{
    const int rc = dem_system_step(s);
    if (rc)
        printf("step %llu failed: %s (%s)\n", (unsigned long long)s->step, dem_strerror(rc),
               s->errmsg);
    return rc;
}

static inline void geom_of(const struct dem_system *s, struct geom *g)
{
    double delx = s->x[0] - s->x[1], dely = s->y[0] - s->y[1];
    dem_box_min_image(&s->box, &delx, &dely);
    const double r = sqrt(delx * delx + dely * dely);
    g->nx = delx / r;
    g->ny = dely / r;
    const double tx = -g->ny, ty = g->nx;
    g->overlap = s->r[0] + s->r[1] - r;
    const double vrx = s->vx[0] - s->vx[1], vry = s->vy[0] - s->vy[1];
    g->vn = vrx * g->nx + vry * g->ny;
    g->vt = vrx * tx + vry * ty;
    const double wr = (s->r[0] * s->w[0] + s->r[1] * s->w[1]) / r;
    const double vtrx = vrx - g->vn * g->nx + dely * wr;
    const double vtry = vry - g->vn * g->ny - delx * wr;
    g->vc = vtrx * tx + vtry * ty;
    g->fn = s->fx[0] * g->nx + s->fy[0] * g->ny;
    g->ft = s->fx[0] * tx + s->fy[0] * ty;
}

#endif
