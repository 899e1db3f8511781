/* integrate.c - velocity Verlet for disks as LAMMPS fix nve/sphere disc: half kick of v and
 * w, drift of x, (forces), half kick. Driven particles are skipped: their motion is set by
 * whoever drives them. Positions are wrapped into the periodic box after every drift, so the
 * state never depends on when the neighbour list was last rebuilt. */
#include "core_internal.h"
#include "par.h"

/* Periodic wrap of one coordinate, written as selects so that the loops vectorise. */
static inline double wrap1(double x, double lo, double l, int32_t *image)
{
    const int up = x >= lo + l, down = x < lo;
    *image += up - down;
    return up ? x - l : (down ? x + l : x);
}

/* Driven particles have dtfm = dtir = dtv = 0 (system.c): for them the kicks and the drift
 * add exact zeros, so one branch-free loop serves all particles. */
DEM_HOT_LOOP static void first(struct dem_system *s, size_t lo, size_t n)
{
    const struct dem_box b = s->box;
    double *restrict x = s->x, *restrict y = s->y, *restrict vx = s->vx, *restrict vy = s->vy;
    double *restrict w = s->w;
    const double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;
    const double *restrict dtfm = s->dtfm, *restrict dtir = s->dtir, *restrict dtv = s->dtv;
    int32_t *restrict ix = s->ix, *restrict iy = s->iy;
    DEM_IVDEP for (size_t i = lo; i < n; i++)
    {
        vx[i] += dtfm[i] * fx[i];
        vy[i] += dtfm[i] * fy[i];
        x[i] = wrap1(x[i] + dtv[i] * vx[i], b.xlo, b.lx, &ix[i]);
        y[i] = wrap1(y[i] + dtv[i] * vy[i], b.ylo, b.ly, &iy[i]);
        w[i] += dtir[i] * tq[i];
    }
}

DEM_HOT_LOOP static void second(struct dem_system *s, size_t lo, size_t n)
{
    double *restrict vx = s->vx, *restrict vy = s->vy, *restrict w = s->w;
    const double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;
    const double *restrict dtfm = s->dtfm, *restrict dtir = s->dtir;
    DEM_IVDEP for (size_t i = lo; i < n; i++)
    {
        vx[i] += dtfm[i] * fx[i];
        vy[i] += dtfm[i] * fy[i];
        w[i] += dtir[i] * tq[i];
    }
}

static void first_share(struct dem_system *s)
{
    size_t lo, hi;
    dem_par_range(s->n, DEM_NL_W, &lo, &hi);
    first(s, lo, hi);
}

static void second_share(struct dem_system *s)
{
    size_t lo, hi;
    dem_par_range(s->n, DEM_NL_W, &lo, &hi);
    second(s, lo, hi);
}

void dem_integrate_first(struct dem_system *s)
{
    DEM_RUN(s, first_share(s));
}

void dem_integrate_second(struct dem_system *s)
{
    DEM_RUN(s, second_share(s));
}
