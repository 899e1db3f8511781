/* system.c - the particle system's lifetime: allocation, validation and set-up, and the
 * velocity-Verlet step that ties integrate.c, neigh.c and contact.c together.
 * It does not know any protocol: protocols call the step's parts themselves. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem.h"

int dem_system_init(struct dem_system *s, size_t n)
{
    memset(s, 0, sizeof *s);
    if (n == 0 || n > UINT32_MAX - 1) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot make a system of %zu particles", n);
        return DEM_EINVAL;
    }
    s->n = n;
    double **d[] = {&s->x, &s->y, &s->vx, &s->vy, &s->w, &s->fx, &s->fy,
                    &s->tq, &s->r, &s->m, &s->dtfm, &s->dtir};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        *d[k] = calloc(n, sizeof(double));
    s->ix = calloc(n, sizeof(int32_t));
    s->iy = calloc(n, sizeof(int32_t));
    s->id = calloc(n, sizeof(int64_t));
    s->type = calloc(n, sizeof(int32_t));
    s->is_driven = calloc(n, 1);
    int ok = s->ix && s->iy && s->id && s->type && s->is_driven;
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        ok = ok && *d[k];
    if (!ok) {
        dem_system_release(s);
        snprintf(s->errmsg, sizeof s->errmsg, "cannot allocate %zu particles", n);
        return DEM_ENOMEM;
    }
    for (size_t i = 0; i < n; i++) {
        s->id[i] = (int64_t)i + 1;
        s->type[i] = 1;
    }
    return DEM_OK;
}

void dem_system_release(struct dem_system *s)
{
    void *p[] = {s->x, s->y, s->vx, s->vy, s->w, s->fx, s->fy, s->tq, s->r, s->m,
                 s->dtfm, s->dtir, s->ix, s->iy, s->id, s->type, s->is_driven};
    for (size_t k = 0; k < sizeof p / sizeof p[0]; k++)
        free(p[k]);
    dem_neigh_release(&s->nl);
    char msg[sizeof s->errmsg];
    memcpy(msg, s->errmsg, sizeof msg);
    memset(s, 0, sizeof *s);
    memcpy(s->errmsg, msg, sizeof msg);
}

static int validate(struct dem_system *s, double skin)
{
    const struct dem_box *b = &s->box;
    if (dem_law_check(&s->law)) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "invalid contact law (kn %g, kt %g, gamma %g/%g, mu %g, dt %g)", s->law.kn,
                 s->law.kt, s->law.gamma_n, s->law.gamma_t, s->law.mu, s->law.dt);
        return DEM_EINVAL;
    }
    if (!isfinite(skin) || skin <= 0.0) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid neighbour skin %g", skin);
        return DEM_EINVAL;
    }
    if (!isfinite(b->xlo) || !isfinite(b->ylo) || !(b->lx > 0.0) || !(b->ly > 0.0) ||
        !isfinite(b->lx) || !isfinite(b->ly)) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid box (%g, %g) + (%g, %g)", b->xlo,
                 b->ylo, b->lx, b->ly);
        return DEM_EINVAL;
    }
    double rmax = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double v[] = {s->x[i], s->y[i], s->vx[i], s->vy[i], s->w[i]};
        for (size_t k = 0; k < 5; k++)
            if (!isfinite(v[k])) {
                snprintf(s->errmsg, sizeof s->errmsg,
                         "particle %lld has a non-finite position or velocity",
                         (long long)s->id[i]);
                return DEM_EINVAL;
            }
        if (!(s->r[i] > 0.0) || !isfinite(s->r[i])) {
            snprintf(s->errmsg, sizeof s->errmsg, "particle %lld has radius %g",
                     (long long)s->id[i], s->r[i]);
            return DEM_EINVAL;
        }
        if (s->r[i] > rmax)
            rmax = s->r[i];
    }
    /* minimum image is unambiguous only if no pair within the cut-off can see two images */
    const double cut = 2.0 * rmax + skin;
    if (b->lx <= 2.0 * cut || b->ly <= 2.0 * cut) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "box %g x %g is too small for particles of radius %g (needs more than %g)",
                 b->lx, b->ly, rmax, 2.0 * cut);
        return DEM_EINVAL;
    }
    return DEM_OK;
}

/* Derived per-particle factors, computed exactly as LAMMPS fix nve/sphere disc computes them
 * (dtf = dt/2, dtfm = dtf / m, dtirotate = (dtf / 0.5) / (r r m)) so that both round alike. */
static void derive(struct dem_system *s)
{
    const double dtf = 0.5 * s->law.dt;
    const double dtfrotate = dtf / 0.5;
    for (size_t i = 0; i < s->n; i++) {
        s->m[i] = DEM_PI * s->r[i] * s->r[i];
        s->dtfm[i] = dtf / s->m[i];
        s->dtir[i] = dtfrotate / (s->r[i] * s->r[i] * s->m[i]);
    }
}

int dem_system_setup(struct dem_system *s, double skin)
{
    int rc = validate(s, skin);
    if (rc)
        return rc;
    derive(s);
    /* wrap into the box, counting images */
    for (size_t i = 0; i < s->n; i++) {
        while (s->x[i] >= s->box.xlo + s->box.lx) {
            s->x[i] -= s->box.lx;
            s->ix[i]++;
        }
        while (s->x[i] < s->box.xlo) {
            s->x[i] += s->box.lx;
            s->ix[i]--;
        }
        while (s->y[i] >= s->box.ylo + s->box.ly) {
            s->y[i] -= s->box.ly;
            s->iy[i]++;
        }
        while (s->y[i] < s->box.ylo) {
            s->y[i] += s->box.ly;
            s->iy[i]--;
        }
    }
    s->nl.skin = skin;
    rc = dem_neigh_build(s);
    if (rc)
        return rc;
    dem_contact_forces(s, 0);
    s->is_setup = 1;
    return DEM_OK;
}

int dem_system_forces(struct dem_system *s, int update_history)
{
    int rc = dem_neigh_update(s);
    if (rc)
        return rc;
    dem_contact_forces(s, update_history);
    return DEM_OK;
}

int dem_system_step(struct dem_system *s)
{
    dem_integrate_first(s);
    int rc = dem_system_forces(s, 1);
    if (rc)
        return rc;
    dem_integrate_second(s);
    s->step++;
    return DEM_OK;
}

int dem_system_run(struct dem_system *s, uint64_t n_steps)
{
    for (uint64_t k = 0; k < n_steps; k++) {
        int rc = dem_system_step(s);
        if (rc)
            return rc;
    }
    return DEM_OK;
}
