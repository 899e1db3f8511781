/* pack.c - a quick dense packing for benchmarks and demonstrations: disks dropped at random
 * (overlaps allowed) at the requested packing fraction, then quenched by DEM steps with a
 * global viscous damping until the overlaps have relaxed. It is deterministic in its seed but
 * is not the paper's quasi-static compression, which the jamming protocol implements. */
#include <math.h>
#include <stdio.h>

#include "dem_core.h"

#define PACK_RELAX_STEPS 3000
#define PACK_DAMPING 0.98 /* velocities are multiplied by this after every relaxation step */

int dem_pack_dense(struct dem_system *s, size_t n, double phi, uint64_t seed,
                   const struct dem_law *law, double skin)
{
    if (n < 2 || !(phi > 0.0 && phi < 1.0)) {
        s->n = 0;
        snprintf(s->errmsg, sizeof s->errmsg,
                 "a packing needs n >= 2 and 0 < phi < 1 (got n = %zu, phi = %g)", n, phi);
        return DEM_EINVAL;
    }
    int rc = dem_system_init(s, n);
    if (rc)
        return rc;
    s->law = *law;
    double area = 0.0;
    for (size_t i = 0; i < n; i++) {
        s->r[i] = (i % 2) ? DEM_R_LARGE : DEM_R_SMALL;
        s->type[i] = (i % 2) ? 2 : 1;
        area += DEM_PI * s->r[i] * s->r[i];
    }
    const double l = sqrt(area / phi);
    s->box = (struct dem_box){0.0, 0.0, l, l};
    struct dem_rng g;
    dem_rng_seed(&g, seed);
    for (size_t i = 0; i < n; i++) {
        s->x[i] = l * dem_rng_uniform(&g);
        s->y[i] = l * dem_rng_uniform(&g);
    }
    rc = dem_system_sort_spatial(s);
    for (size_t i = 0; rc == DEM_OK && i < n; i++)
        s->id[i] = (int64_t)i + 1;
    if (rc == DEM_OK)
        rc = dem_system_setup(s, skin);
    for (int k = 0; rc == DEM_OK && k < PACK_RELAX_STEPS; k++) {
        rc = dem_system_step(s);
        for (size_t i = 0; i < n; i++) {
            s->vx[i] *= PACK_DAMPING;
            s->vy[i] *= PACK_DAMPING;
            s->w[i] *= PACK_DAMPING;
        }
    }
    if (rc == DEM_OK) {
        for (size_t i = 0; i < n; i++)
            s->vx[i] = s->vy[i] = s->w[i] = 0.0;
        s->step = 0;
        dem_contact_forces(s, 0);
    }
    if (rc)
        dem_system_release(s);
    return rc;
}
