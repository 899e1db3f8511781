/* integrate.c - velocity Verlet for disks as LAMMPS fix nve/sphere disc: half kick of v and
 * w, drift of x, (forces), half kick. Driven particles are skipped: their motion is set by
 * whoever drives them. Positions are wrapped into the periodic box after every drift, so the
 * state never depends on when the neighbour list was last rebuilt. Between two steps of
 * dem_system_run the second half kick, the next first half kick and drift and the neighbour
 * check are one pass (dem_integrate_second_first). */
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

/* The second half kick of one step, then the first half kick and drift of the next (the
 * operations of second() then first(), particle by particle), and the neighbour list's
 * displacement check on the new positions (neigh.c): one pass instead of three. Returns 1 if
 * some particle of lo..hi-1 moved more than sqrt(limit) since the last build. */
DEM_HOT_LOOP static int second_first(struct dem_system *s, double limit, size_t lo, size_t n)
{
    const struct dem_box b = s->box;
    double *restrict x = s->x, *restrict y = s->y, *restrict vx = s->vx, *restrict vy = s->vy;
    double *restrict w = s->w;
    const double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;
    const double *restrict dtfm = s->dtfm, *restrict dtir = s->dtir, *restrict dtv = s->dtv;
    const double *restrict x0 = s->nl.x0, *restrict y0 = s->nl.y0;
    int32_t *restrict ix = s->ix, *restrict iy = s->iy;
    const double lx = b.lx, ly = b.ly;
    long beyond = 0;
    DEM_IVDEP for (size_t i = lo; i < n; i++)
    {
        double u = vx[i] + dtfm[i] * fx[i], v = vy[i] + dtfm[i] * fy[i];
        const double spin = w[i] + dtir[i] * tq[i];
        u += dtfm[i] * fx[i];
        v += dtfm[i] * fy[i];
        vx[i] = u;
        vy[i] = v;
        const double xn = wrap1(x[i] + dtv[i] * u, b.xlo, b.lx, &ix[i]);
        const double yn = wrap1(y[i] + dtv[i] * v, b.ylo, b.ly, &iy[i]);
        x[i] = xn;
        y[i] = yn;
        w[i] = spin + dtir[i] * tq[i];
        double dx = xn - x0[i], dy = yn - y0[i];
        dx = dx > 0.5 * lx ? dx - lx : (dx < -0.5 * lx ? dx + lx : dx);
        dy = dy > 0.5 * ly ? dy - ly : (dy < -0.5 * ly ? dy + ly : dy);
        beyond |= dx * dx + dy * dy > limit;
    }
    return beyond != 0;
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

int dem_integrate_second_first(struct dem_system *s)
{
    const double limit = 0.25 * s->nl.skin * s->nl.skin; /* (skin / 2)^2, as neigh.c */
    const int nt = dem_threads(s);
    if (nt == 1)
        return second_first(s, limit, 0, s->n);
    int beyond = 0;
    _Pragma("omp parallel num_threads(nt) reduction(| : beyond)")
    {
        size_t lo, hi;
        dem_par_range(s->n, DEM_NL_W, &lo, &hi);
        beyond |= second_first(s, limit, lo, hi);
    }
    return beyond;
}
