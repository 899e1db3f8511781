/* d2min.c - non-affine motion over a shear cycle: the paper's contact-based D2min and the
 * Falk-Langer local best-fit D2min (definitions in dem.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"

static int check_pairs(size_t n, size_t n_pairs, const uint32_t *pi, const uint32_t *pj)
{
    if (n_pairs && (!pi || !pj))
        return DEM_EINVAL;
    for (size_t k = 0; k < n_pairs; k++)
        if (pi[k] >= n || pj[k] >= n || pi[k] == pj[k])
            return DEM_EINVAL;
    return 0;
}

static int average(size_t n, const double *d2, const uint8_t *is_included, double *mean,
                   size_t *n_used)
{
    double s = 0.0;
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        if (d2[i] >= 0.0 && (!is_included || is_included[i])) {
            s += d2[i];
            m++;
        }
    if (n_used)
        *n_used = m;
    if (m == 0)
        return DEM_EINVAL;
    if (mean)
        *mean = s / (double)m;
    return 0;
}

int dem_d2min_contact(size_t n, const double *x0, const double *y0, const double *x,
                      const double *y, const double F[4], size_t n_pairs, const uint32_t *pi,
                      const uint32_t *pj, const uint8_t *is_included, double *d2, double *mean,
                      size_t *n_used)
{
    if (n == 0 || !x0 || !y0 || !x || !y || !d2)
        return DEM_EINVAL;
    int rc = check_pairs(n, n_pairs, pi, pj);
    if (rc)
        return rc;
    const double fxx = F ? F[0] : 1.0, fxy = F ? F[1] : 0.0;
    const double fyx = F ? F[2] : 0.0, fyy = F ? F[3] : 1.0;
    double *drx = malloc(n * sizeof *drx), *dry = malloc(n * sizeof *dry);
    double *sx = calloc(n, sizeof *sx), *sy = calloc(n, sizeof *sy);
    size_t *cnt = calloc(n, sizeof *cnt);
    if (!drx || !dry || !sx || !sy || !cnt) {
        rc = DEM_ENOMEM;
        goto out;
    }
    for (size_t i = 0; i < n; i++) {
        drx[i] = x[i] - (fxx * x0[i] + fxy * y0[i]);
        dry[i] = y[i] - (fyx * x0[i] + fyy * y0[i]);
    }
    for (size_t k = 0; k < n_pairs; k++) {
        size_t i = pi[k], j = pj[k];
        sx[i] += drx[j], sy[i] += dry[j], cnt[i]++;
        sx[j] += drx[i], sy[j] += dry[i], cnt[j]++;
    }
    for (size_t i = 0; i < n; i++) {
        if (cnt[i] == 0) {
            d2[i] = -1.0;
            continue;
        }
        double ex = drx[i] - sx[i] / (double)cnt[i], ey = dry[i] - sy[i] / (double)cnt[i];
        d2[i] = ex * ex + ey * ey;
    }
    rc = average(n, d2, is_included, mean, n_used);
out:
    free(drx), free(dry), free(sx), free(sy), free(cnt);
    return rc;
}

/* Pair (i, j) of the Falk-Langer fit: its reference separation r (minimum image) and its
 * relative displacement u since the reference. */
static inline void pair_ru(const double *x0, const double *y0, const double *x, const double *y,
                           const struct dem_box *box, size_t i, size_t j, double *rx, double *ry,
                           double *ux, double *uy)
{
    *rx = x0[j] - x0[i];
    *ry = y0[j] - y0[i];
    if (box)
        dem_box_min_image(box, rx, ry);
    *ux = (x[j] - x0[j]) - (x[i] - x0[i]);
    *uy = (y[j] - y0[j]) - (y[i] - y0[i]);
}

int dem_d2min_falk_langer(size_t n, const double *x0, const double *y0, const double *x,
                          const double *y, const struct dem_box *box, size_t n_pairs,
                          const uint32_t *pi, const uint32_t *pj, const uint8_t *is_included,
                          double *d2, double *mean, size_t *n_used)
{
    if (n == 0 || !x0 || !y0 || !x || !y || !d2)
        return DEM_EINVAL;
    int rc = check_pairs(n, n_pairs, pi, pj);
    if (rc)
        return rc;
    /* per disk: X = sum u_ij r0_ij^T and Y = sum r0_ij r0_ij^T over its contacts, u_ij the
     * relative displacement; the best fit is E = X Y^-1 */
    enum { NF = 7 };
    double *acc = calloc(n * NF, sizeof *acc);
    if (!acc)
        return DEM_ENOMEM;
    for (size_t k = 0; k < n_pairs; k++) {
        const size_t i = pi[k], j = pj[k];
        double rx, ry, ux, uy;
        pair_ru(x0, y0, x, y, box, i, j, &rx, &ry, &ux, &uy);
        /* the pair enters i with (r, u) and j with (-r, -u): the same products */
        const double p[NF] = {ux * rx, ux * ry, uy * rx, uy * ry, rx * rx, rx * ry, ry * ry};
        for (int f = 0; f < NF; f++) {
            acc[i * NF + f] += p[f];
            acc[j * NF + f] += p[f];
        }
    }
    size_t *cnt = calloc(n, sizeof *cnt);
    if (!cnt) {
        free(acc);
        return DEM_ENOMEM;
    }
    for (size_t k = 0; k < n_pairs; k++)
        cnt[pi[k]]++, cnt[pj[k]]++;
    /* E_i = X Y^-1 into acc[i * NF + 0..3] (d2 = -1 marks an undetermined fit), then the
     * residual sum |u - E r|^2 in a second pass over the pairs: summing the residuals directly
     * keeps an exact fit at rounding level (Z - tr(X Y^-1 X^T) would cancel to ~1e-17) */
    for (size_t i = 0; i < n; i++) {
        double *a = &acc[i * NF];
        double yxx = a[4], yxy = a[5], yyy = a[6];
        double det = yxx * yyy - yxy * yxy;
        if (cnt[i] < 2 || !(det > 1e-12 * (yxx + yyy) * (yxx + yyy))) {
            d2[i] = -1.0;
            continue;
        }
        double ixx = yyy / det, ixy = -yxy / det, iyy = yxx / det;
        double exx = a[0] * ixx + a[1] * ixy, exy = a[0] * ixy + a[1] * iyy;
        double eyx = a[2] * ixx + a[3] * ixy, eyy = a[2] * ixy + a[3] * iyy;
        a[0] = exx, a[1] = exy, a[2] = eyx, a[3] = eyy;
        d2[i] = 0.0;
    }
    for (size_t k = 0; k < n_pairs; k++) {
        const size_t i = pi[k], j = pj[k];
        double rx, ry, ux, uy;
        pair_ru(x0, y0, x, y, box, i, j, &rx, &ry, &ux, &uy);
        const size_t ij[2] = {i, j};
        for (int s = 0; s < 2; s++) { /* (r, u) for i and (-r, -u) for j: the same residual */
            size_t q = ij[s];
            if (d2[q] < 0.0)
                continue;
            const double *e = &acc[q * NF];
            double wx = ux - (e[0] * rx + e[1] * ry), wy = uy - (e[2] * rx + e[3] * ry);
            d2[q] += wx * wx + wy * wy;
        }
    }
    for (size_t i = 0; i < n; i++)
        if (d2[i] >= 0.0)
            d2[i] /= (double)cnt[i];
    free(acc);
    free(cnt);
    return average(n, d2, is_included, mean, n_used);
}
