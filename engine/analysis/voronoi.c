/* voronoi.c - the radical (Laguerre) Voronoi tessellation of disks, periodic or not.
 *
 * Cell of disk i: the points p with pi(p, i) = |p - x_i|^2 - R_i^2 <= pi(p, j) for every other
 * disk (or periodic image) j. With d = x_j - x_i and p relative to x_i, that is the half-plane
 *     p . d <= c_ij = (|d|^2 + R_i^2 - R_j^2) / 2,
 * whose boundary (the radical line) crosses the centre line at distance c_ij / |d| from x_i:
 * for touching disks, |d| = R_i + R_j, that is exactly R_i, the contact point.
 *
 * Algorithm (O(N) for a packing): the disks go into a cell list. For disk i, a square of
 * half-width rc around x_i is clipped (Sutherland-Hodgman on a convex polygon) by the
 * half-planes of all disks within rc, nearest first. The result is certain once no disk
 * beyond rc can cut it: a disk at distance t >= rc cuts a vertex v only if
 * |v| t > (t^2 + R_i^2 - R_j^2) / 2, impossible for every t >= rc when
 *     rc >= v_max + sqrt(v_max^2 + R_max^2 - R_i^2),
 * v_max the largest vertex distance. Otherwise rc doubles and the cell is redone. In a periodic
 * box the images of all disks (including i's own) take part, so every cell is bounded; in an
 * open set the hull disks' cells are unbounded, detected once rc spans the whole set and an
 * edge of the construction square survives.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"

struct dem_voronoi_cand {
    double dx, dy, d2;
    size_t j;
};

static int cand_cmp(const void *a, const void *b)
{
    const struct dem_voronoi_cand *p = a, *q = b;
    if (p->d2 < q->d2)
        return -1;
    if (p->d2 > q->d2)
        return 1;
    return (p->j > q->j) - (p->j < q->j);
}

static long floor_div(long a, long b)
{
    long q = a / b;
    if ((a % b != 0) && ((a < 0) != (b < 0)))
        q--;
    return q;
}

void dem_voronoi_release(struct dem_voronoi *v)
{
    free(v->x);
    free(v->y);
    free(v->r);
    free(v->cell_first);
    free(v->cell_item);
    free(v->cand);
    free(v->vx);
    free(v->vy);
    free(v->nbr);
    free(v->sx);
    free(v->sy);
    free(v->snbr);
    memset(v, 0, sizeof *v);
}

static size_t cell_coord(double u, double lo, double h, size_t nc)
{
    double f = floor((u - lo) / h);
    if (!(f >= 0.0))
        return 0;
    if (f >= (double)nc)
        return nc - 1;
    return (size_t)f;
}

int dem_voronoi_init(struct dem_voronoi *v, size_t n, const double *x, const double *y,
                     const double *r, const struct dem_box *box, int is_periodic)
{
    memset(v, 0, sizeof *v);
    if (n == 0 || !x || !y || !r || (is_periodic && !box))
        return DEM_EINVAL;
    if (is_periodic && !(box->lx > 0.0 && box->ly > 0.0 && isfinite(box->lx) && isfinite(box->ly)))
        return DEM_EINVAL;
    for (size_t i = 0; i < n; i++)
        if (!(isfinite(x[i]) && isfinite(y[i]) && isfinite(r[i]) && r[i] >= 0.0))
            return DEM_EINVAL;

    v->n = n;
    v->is_periodic = is_periodic ? 1 : 0;
    v->x = malloc(n * sizeof *v->x);
    v->y = malloc(n * sizeof *v->y);
    v->r = malloc(n * sizeof *v->r);
    v->cell_item = malloc(n * sizeof *v->cell_item);
    if (!v->x || !v->y || !v->r || !v->cell_item)
        goto nomem;

    if (v->is_periodic) {
        v->box = *box;
        for (size_t i = 0; i < n; i++) {
            double ux = x[i] - box->xlo, uy = y[i] - box->ylo;
            ux -= box->lx * floor(ux / box->lx);
            uy -= box->ly * floor(uy / box->ly);
            if (ux >= box->lx) /* rounding of a tiny negative ux */
                ux = 0.0;
            if (uy >= box->ly)
                uy = 0.0;
            v->x[i] = box->xlo + ux;
            v->y[i] = box->ylo + uy;
        }
    } else {
        double x0 = x[0], x1 = x[0], y0 = y[0], y1 = y[0];
        for (size_t i = 0; i < n; i++) {
            x0 = fmin(x0, x[i]);
            x1 = fmax(x1, x[i]);
            y0 = fmin(y0, y[i]);
            y1 = fmax(y1, y[i]);
            v->x[i] = x[i];
            v->y[i] = y[i];
        }
        v->box.xlo = x0;
        v->box.ylo = y0;
        v->box.lx = x1 - x0;
        v->box.ly = y1 - y0;
    }
    v->r_max = 0.0;
    for (size_t i = 0; i < n; i++) {
        v->r[i] = r[i];
        v->r_max = fmax(v->r_max, r[i]);
    }

    /* spacing: sqrt(area per disk); an open set of collinear or coincident centres gets a
     * spacing from the radii or from 1 */
    double area = v->box.lx * v->box.ly;
    if (!(area > 0.0)) {
        double ext = fmax(v->box.lx, v->box.ly);
        area = ext > 0.0 ? ext * ext : fmax(v->r_max * v->r_max, 1.0);
    }
    v->spacing = sqrt(area / (double)n);
    /* periodic: the grid must tile the box exactly; open: any extent >= the centres' */
    double lx = v->is_periodic ? v->box.lx : fmax(v->box.lx, v->spacing);
    double ly = v->is_periodic ? v->box.ly : fmax(v->box.ly, v->spacing);
    double ncx_f = floor(lx / v->spacing), ncy_f = floor(ly / v->spacing);
    v->ncx = ncx_f < 1.0 ? 1 : (ncx_f > 4096.0 ? 4096 : (size_t)ncx_f);
    v->ncy = ncy_f < 1.0 ? 1 : (ncy_f > 4096.0 ? 4096 : (size_t)ncy_f);
    v->hx = lx / (double)v->ncx;
    v->hy = ly / (double)v->ncy;

    size_t nc = v->ncx * v->ncy;
    v->cell_first = calloc(nc + 1, sizeof *v->cell_first);
    if (!v->cell_first)
        goto nomem;
    for (size_t i = 0; i < n; i++) {
        size_t c = cell_coord(v->y[i], v->box.ylo, v->hy, v->ncy) * v->ncx +
                   cell_coord(v->x[i], v->box.xlo, v->hx, v->ncx);
        v->cell_first[c + 1]++;
    }
    for (size_t c = 0; c < nc; c++)
        v->cell_first[c + 1] += v->cell_first[c];
    size_t *fill = malloc(nc * sizeof *fill);
    if (!fill)
        goto nomem;
    memcpy(fill, v->cell_first, nc * sizeof *fill);
    for (size_t i = 0; i < n; i++) {
        size_t c = cell_coord(v->y[i], v->box.ylo, v->hy, v->ncy) * v->ncx +
                   cell_coord(v->x[i], v->box.xlo, v->hx, v->ncx);
        v->cell_item[fill[c]++] = i;
    }
    free(fill);
    return 0;
nomem:
    dem_voronoi_release(v);
    return DEM_ENOMEM;
}

static int push_cand(struct dem_voronoi *v, double dx, double dy, double d2, size_t j)
{
    if (v->n_cand == v->cap_cand) {
        size_t cap = v->cap_cand ? 2 * v->cap_cand : 64;
        struct dem_voronoi_cand *p = realloc(v->cand, cap * sizeof *p);
        if (!p)
            return DEM_ENOMEM;
        v->cand = p;
        v->cap_cand = cap;
    }
    v->cand[v->n_cand++] = (struct dem_voronoi_cand){dx, dy, d2, j};
    return 0;
}

/* All disks and images j != i (own images included) within rc of disk i. */
static int gather(struct dem_voronoi *v, size_t i, double rc)
{
    const double xi = v->x[i], yi = v->y[i], rc2 = rc * rc;
    const long cx = (long)cell_coord(xi, v->box.xlo, v->hx, v->ncx);
    const long cy = (long)cell_coord(yi, v->box.ylo, v->hy, v->ncy);
    const long ncx = (long)v->ncx, ncy = (long)v->ncy;
    long mx = (long)ceil(rc / v->hx), my = (long)ceil(rc / v->hy);
    long ax0 = cx - mx, ax1 = cx + mx, ay0 = cy - my, ay1 = cy + my;
    if (!v->is_periodic) {
        ax0 = ax0 < 0 ? 0 : ax0;
        ay0 = ay0 < 0 ? 0 : ay0;
        ax1 = ax1 > ncx - 1 ? ncx - 1 : ax1;
        ay1 = ay1 > ncy - 1 ? ncy - 1 : ay1;
    }
    v->n_cand = 0;
    for (long ay = ay0; ay <= ay1; ay++) {
        long sy = floor_div(ay, ncy), wy = ay - sy * ncy;
        for (long ax = ax0; ax <= ax1; ax++) {
            long sx = floor_div(ax, ncx), wx = ax - sx * ncx;
            size_t c = (size_t)wy * v->ncx + (size_t)wx;
            double shx = (double)sx * v->box.lx, shy = (double)sy * v->box.ly;
            for (size_t k = v->cell_first[c]; k < v->cell_first[c + 1]; k++) {
                size_t j = v->cell_item[k];
                if (j == i && sx == 0 && sy == 0)
                    continue;
                double dx = (v->x[j] + shx) - xi, dy = (v->y[j] + shy) - yi;
                double d2 = dx * dx + dy * dy;
                if (d2 <= rc2) {
                    int rc_ = push_cand(v, dx, dy, d2, j);
                    if (rc_)
                        return rc_;
                }
            }
        }
    }
    qsort(v->cand, v->n_cand, sizeof *v->cand, cand_cmp);
    return 0;
}

static int reserve_v(struct dem_voronoi *v, size_t need)
{
    if (need <= v->cap_v)
        return 0;
    size_t cap = v->cap_v ? v->cap_v : 32;
    while (cap < need)
        cap *= 2;
    double *a = realloc(v->vx, cap * sizeof *a);
    if (!a)
        return DEM_ENOMEM;
    v->vx = a;
    a = realloc(v->vy, cap * sizeof *a);
    if (!a)
        return DEM_ENOMEM;
    v->vy = a;
    a = realloc(v->sx, cap * sizeof *a);
    if (!a)
        return DEM_ENOMEM;
    v->sx = a;
    a = realloc(v->sy, cap * sizeof *a);
    if (!a)
        return DEM_ENOMEM;
    v->sy = a;
    long *l = realloc(v->nbr, cap * sizeof *l);
    if (!l)
        return DEM_ENOMEM;
    v->nbr = l;
    l = realloc(v->snbr, cap * sizeof *l);
    if (!l)
        return DEM_ENOMEM;
    v->snbr = l;
    v->cap_v = cap;
    return 0;
}

/* Clips the polygon (relative coordinates) by p . (ax, ay) <= c; the new edge is labelled
 * with j. Points on the line count as inside. */
static int clip(struct dem_voronoi *v, double ax, double ay, double c, long j)
{
    int rc = reserve_v(v, v->nv + 1);
    if (rc)
        return rc;
    size_t m = 0;
    const size_t nv = v->nv;
    for (size_t k = 0; k < nv; k++) {
        size_t k1 = k + 1 == nv ? 0 : k + 1;
        double s0 = ax * v->vx[k] + ay * v->vy[k] - c;
        double s1 = ax * v->vx[k1] + ay * v->vy[k1] - c;
        int in0 = s0 <= 0.0, in1 = s1 <= 0.0;
        if (in0) {
            v->sx[m] = v->vx[k];
            v->sy[m] = v->vy[k];
            v->snbr[m++] = v->nbr[k];
        }
        if (in0 != in1) {
            double t = s0 / (s0 - s1);
            v->sx[m] = v->vx[k] + t * (v->vx[k1] - v->vx[k]);
            v->sy[m] = v->vy[k] + t * (v->vy[k1] - v->vy[k]);
            v->snbr[m++] = in0 ? j : v->nbr[k];
        }
    }
    /* a convex polygon cut by a line gains at most one vertex */
    double *t;
    t = v->vx, v->vx = v->sx, v->sx = t;
    t = v->vy, v->vy = v->sy, v->sy = t;
    long *l = v->nbr;
    v->nbr = v->snbr;
    v->snbr = l;
    v->nv = m;
    return 0;
}

static double vmax2_of(const struct dem_voronoi *v)
{
    double m = 0.0;
    for (size_t k = 0; k < v->nv; k++)
        m = fmax(m, v->vx[k] * v->vx[k] + v->vy[k] * v->vy[k]);
    return m;
}

int dem_voronoi_cell(struct dem_voronoi *v, size_t i, double *area)
{
    if (i >= v->n || !area)
        return DEM_EINVAL;
    const double ri2 = v->r[i] * v->r[i];
    const double dmax = fmax(0.0, v->r_max * v->r_max - ri2);
    /* an open set: beyond this cutoff every disk has been seen */
    const double rc_all = 1.000001 * hypot(v->box.lx, v->box.ly) + v->spacing;
    /* periodic: the own images bound the cell well inside this; a guard against a bug */
    const double rc_cap = 8.0 * (v->box.lx + v->box.ly) + 8.0 * v->r_max + 8.0 * v->spacing;
    double rc = 2.0 * v->r_max + 3.0 * v->spacing;
    int rcode;
    for (;;) {
        if ((rcode = gather(v, i, rc)))
            return rcode;
        if ((rcode = reserve_v(v, 4)))
            return rcode;
        const double L = rc;
        v->nv = 4;
        v->vx[0] = -L, v->vy[0] = -L, v->nbr[0] = -1;
        v->vx[1] = L, v->vy[1] = -L, v->nbr[1] = -1;
        v->vx[2] = L, v->vy[2] = L, v->nbr[2] = -1;
        v->vx[3] = -L, v->vy[3] = L, v->nbr[3] = -1;
        double vm2 = 2.0 * L * L;
        for (size_t k = 0; k < v->n_cand && v->nv > 0; k++) {
            const struct dem_voronoi_cand *q = &v->cand[k];
            const double rj = v->r[q->j];
            const double c = 0.5 * (q->d2 + ri2 - rj * rj);
            if (c > 0.0 && vm2 * q->d2 <= c * c)
                continue; /* the line lies beyond every vertex */
            if ((rcode = clip(v, q->dx, q->dy, c, (long)q->j)))
                return rcode;
            vm2 = vmax2_of(v);
        }
        const double vmax = sqrt(vm2);
        int is_certain = v->nv == 0 || rc >= vmax + sqrt(vm2 + dmax);
        if (!v->is_periodic && rc >= rc_all)
            is_certain = 1;
        if (is_certain)
            break;
        rc *= 2.0;
        if (v->is_periodic && rc > rc_cap)
            return DEM_EINVAL;
    }
    v->rc_used = rc;

    int is_bounded = 1;
    double a2 = 0.0;
    for (size_t k = 0; k < v->nv; k++) {
        size_t k1 = k + 1 == v->nv ? 0 : k + 1;
        a2 += v->vx[k] * v->vy[k1] - v->vx[k1] * v->vy[k];
        if (v->nbr[k] < 0)
            is_bounded = 0;
    }
    for (size_t k = 0; k < v->nv; k++) {
        v->vx[k] += v->x[i];
        v->vy[k] += v->y[i];
    }
    *area = is_bounded ? 0.5 * a2 : DEM_VORONOI_UNBOUNDED;
    return 0;
}

int dem_voronoi_areas(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, int is_periodic, double *area)
{
    if (!area)
        return DEM_EINVAL;
    struct dem_voronoi v;
    int rc = dem_voronoi_init(&v, n, x, y, r, box, is_periodic);
    if (rc)
        return rc;
    for (size_t i = 0; i < n && rc == 0; i++)
        rc = dem_voronoi_cell(&v, i, &area[i]);
    dem_voronoi_release(&v);
    return rc;
}

void dem_voronoi_local_phi(size_t n, const double *r, const double *area, double *phi)
{
    for (size_t i = 0; i < n; i++)
        phi[i] = area[i] > 0.0 ? DEM_PI * r[i] * r[i] / area[i] : -1.0;
}
