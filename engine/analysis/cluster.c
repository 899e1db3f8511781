/* cluster.c - geometric contacts of a frame and the clustering level of labelled disks
 * (MODEL.md 6): the top fraction of disks by some value, the connected components of the
 * labelled disks in contact (r_ij < R_i + R_j, from the frame's positions and radii, not from
 * a force list), the largest one over the number labelled. Pure functions on arrays.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"

struct ranked {
    double v;
    size_t i;
};

/* larger value first; equal values by index, so that the choice is reproducible */
static int cmp_ranked(const void *a, const void *b)
{
    const struct ranked *x = a, *y = b;
    if (x->v != y->v)
        return x->v > y->v ? -1 : 1;
    return x->i < y->i ? -1 : (x->i > y->i);
}

int dem_cluster_top(size_t n, const double *value, const uint8_t *is_included, double fraction,
                    uint8_t *is_labelled, size_t *n_labelled)
{
    if (!value || !is_labelled || !(fraction > 0.0) || fraction > 1.0)
        return DEM_EINVAL;
    struct ranked *rk = malloc((n + 1) * sizeof *rk);
    if (!rk)
        return DEM_ENOMEM;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        is_labelled[i] = 0;
        if ((!is_included || is_included[i]) && isfinite(value[i]))
            rk[m++] = (struct ranked){value[i], i};
    }
    size_t k = (size_t)floor(fraction * (double)m + 0.5);
    if (k == 0 && m > 0)
        k = 1;
    qsort(rk, m, sizeof *rk, cmp_ranked);
    for (size_t q = 0; q < k; q++)
        is_labelled[rk[q].i] = 1;
    free(rk);
    if (n_labelled)
        *n_labelled = k;
    return m ? DEM_OK : DEM_EINVAL;
}

static size_t find(size_t *parent, size_t a)
{
    while (parent[a] != a) {
        parent[a] = parent[parent[a]];
        a = parent[a];
    }
    return a;
}

static int touching(const double *x, const double *y, const double *r, const struct dem_box *box,
                    size_t i, size_t j)
{
    double dx = x[j] - x[i], dy = y[j] - y[i];
    if (box)
        dem_box_min_image(box, &dx, &dy);
    const double s = r[i] + r[j];
    return dx * dx + dy * dy < s * s;
}

/* All pairs of the m labelled disks: O(m^2), m is 5% of the disks (250 at N = 5000). */
int dem_cluster_level(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, const uint8_t *is_labelled, double *level,
                      size_t *largest)
{
    if (!x || !y || !r || !is_labelled || !level)
        return DEM_EINVAL;
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        m += is_labelled[i] != 0;
    if (m == 0)
        return DEM_EINVAL;
    size_t *idx = malloc(m * sizeof *idx), *parent = malloc(m * sizeof *parent);
    size_t *size = calloc(m, sizeof *size);
    if (!idx || !parent || !size) {
        free(idx);
        free(parent);
        free(size);
        return DEM_ENOMEM;
    }
    for (size_t i = 0, q = 0; i < n; i++)
        if (is_labelled[i])
            idx[q++] = i;
    for (size_t a = 0; a < m; a++)
        parent[a] = a;
    for (size_t a = 0; a < m; a++)
        for (size_t b = a + 1; b < m; b++)
            if (touching(x, y, r, box, idx[a], idx[b])) {
                size_t ra = find(parent, a), rb = find(parent, b);
                if (ra != rb)
                    parent[ra] = rb;
            }
    size_t best = 0;
    for (size_t a = 0; a < m; a++) {
        size_t s = ++size[find(parent, a)];
        if (s > best)
            best = s;
    }
    free(idx);
    free(parent);
    free(size);
    *level = (double)best / (double)m;
    if (largest)
        *largest = best;
    return DEM_OK;
}

void dem_cluster_pairs_release(struct dem_pairs *p)
{
    free(p->i);
    free(p->j);
    memset(p, 0, sizeof *p);
}

static int push_pair(struct dem_pairs *p, size_t i, size_t j)
{
    if (p->n == p->cap) {
        size_t cap = p->cap ? 2 * p->cap : 1024;
        uint32_t *a = realloc(p->i, cap * sizeof *a);
        if (!a)
            return DEM_ENOMEM;
        p->i = a;
        uint32_t *b = realloc(p->j, cap * sizeof *b);
        if (!b)
            return DEM_ENOMEM;
        p->j = b;
        p->cap = cap;
    }
    p->i[p->n] = (uint32_t)i;
    p->j[p->n] = (uint32_t)j;
    p->n++;
    return DEM_OK;
}

/* Bins of side 2 r_max over the bounding box; each pair is found once, from the lower index. */
int dem_cluster_contacts(size_t n, const double *x, const double *y, const double *r,
                         struct dem_pairs *out)
{
    memset(out, 0, sizeof *out);
    if (n == 0 || n > UINT32_MAX || !x || !y || !r)
        return DEM_EINVAL;
    double xlo = x[0], xhi = x[0], ylo = y[0], yhi = y[0], rmax = 0.0;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i]) || !isfinite(y[i]) || !(r[i] >= 0.0))
            return DEM_EINVAL;
        xlo = fmin(xlo, x[i]), xhi = fmax(xhi, x[i]);
        ylo = fmin(ylo, y[i]), yhi = fmax(yhi, y[i]);
        rmax = fmax(rmax, r[i]);
    }
    const double h = rmax > 0.0 ? 2.0 * rmax : 1.0;
    size_t nx = (size_t)((xhi - xlo) / h) + 1, ny = (size_t)((yhi - ylo) / h) + 1;
    if (nx * ny > 4 * n + 16) /* a sparse set: no more cells than about 4 per disk */
        return DEM_EINVAL;
    size_t *head = malloc(nx * ny * sizeof *head), *next = malloc(n * sizeof *next);
    int rc = head && next ? DEM_OK : DEM_ENOMEM;
    for (size_t c = 0; !rc && c < nx * ny; c++)
        head[c] = SIZE_MAX;
    for (size_t i = n; !rc && i-- > 0;) {
        size_t c = (size_t)((y[i] - ylo) / h) * nx + (size_t)((x[i] - xlo) / h);
        next[i] = head[c];
        head[c] = i;
    }
    for (size_t i = 0; !rc && i < n; i++) {
        const size_t cx = (size_t)((x[i] - xlo) / h), cy = (size_t)((y[i] - ylo) / h);
        for (size_t by = cy ? cy - 1 : 0; !rc && by <= cy + 1 && by < ny; by++)
            for (size_t bx = cx ? cx - 1 : 0; !rc && bx <= cx + 1 && bx < nx; bx++)
                for (size_t j = head[by * nx + bx]; !rc && j != SIZE_MAX; j = next[j])
                    if (j > i && touching(x, y, r, NULL, i, j))
                        rc = push_pair(out, i, j);
    }
    free(head);
    free(next);
    if (rc)
        dem_cluster_pairs_release(out);
    return rc;
}
