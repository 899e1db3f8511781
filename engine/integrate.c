/* integrate.c - velocity Verlet for disks as LAMMPS fix nve/sphere disc: half kick of v and
 * w, drift of x, (forces), half kick. Driven particles are skipped: their motion is set by
 * whoever drives them. Positions are wrapped into the periodic box after every drift, so the
 * state never depends on when the neighbour list was last rebuilt. */
#include "dem.h"

static void wrap(struct dem_system *s, size_t i)
{
    const struct dem_box *b = &s->box;
    if (s->x[i] >= b->xlo + b->lx) {
        s->x[i] -= b->lx;
        s->ix[i]++;
    } else if (s->x[i] < b->xlo) {
        s->x[i] += b->lx;
        s->ix[i]--;
    }
    if (s->y[i] >= b->ylo + b->ly) {
        s->y[i] -= b->ly;
        s->iy[i]++;
    } else if (s->y[i] < b->ylo) {
        s->y[i] += b->ly;
        s->iy[i]--;
    }
}

void dem_integrate_first(struct dem_system *s)
{
    const double dtv = s->law.dt;
    for (size_t i = 0; i < s->n; i++) {
        if (!s->is_driven[i]) {
            const double dtfm = s->dtfm[i];
            s->vx[i] += dtfm * s->fx[i];
            s->vy[i] += dtfm * s->fy[i];
            s->x[i] += dtv * s->vx[i];
            s->y[i] += dtv * s->vy[i];
            s->w[i] += s->dtir[i] * s->tq[i];
        }
        wrap(s, i);
    }
}

void dem_integrate_second(struct dem_system *s)
{
    for (size_t i = 0; i < s->n; i++) {
        if (s->is_driven[i])
            continue;
        const double dtfm = s->dtfm[i];
        s->vx[i] += dtfm * s->fx[i];
        s->vy[i] += dtfm * s->fy[i];
        s->w[i] += s->dtir[i] * s->tq[i];
    }
}
