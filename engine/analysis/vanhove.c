/* vanhove.c - the self part of the Van Hove function of one-cycle displacements, G_s(d_x, 1),
 * as a histogram accumulated over many cycles, and the exponential fit of its tail
 * (MODEL.md 6; definitions in dem.h). It only counts: which cycles and which scale to use is
 * the caller's choice (the analysis uses the mobile disks of the cycles with t_w Gamma >= 20,
 * each cycle scaled by its own sqrt(<dx_i^2>)).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"

int dem_vanhove_init(struct dem_vanhove *g, size_t n_bins, double width)
{
    memset(g, 0, sizeof *g);
    if (n_bins == 0 || !(width > 0.0) || !isfinite(width))
        return DEM_EINVAL;
    g->count = calloc(n_bins, sizeof *g->count);
    if (!g->count)
        return DEM_ENOMEM;
    g->n_bins = n_bins;
    g->width = width;
    return DEM_OK;
}

void dem_vanhove_release(struct dem_vanhove *g)
{
    free(g->count);
    g->count = NULL;
    g->n_bins = 0;
}

int dem_vanhove_add(struct dem_vanhove *g, size_t n, const double *d, double scale,
                    const uint8_t *is_included)
{
    if (!g->count || !d || !(scale > 0.0) || !isfinite(scale))
        return DEM_EINVAL;
    for (size_t i = 0; i < n; i++) {
        if (is_included && !is_included[i])
            continue;
        const double v = fabs(d[i]) / scale;
        const double b = floor(v / g->width);
        if (b < (double)g->n_bins)
            g->count[(size_t)b] += 1.0;
        else
            g->n_over += 1.0;
        g->n_total += 1.0;
    }
    return DEM_OK;
}

int dem_vanhove_density(const struct dem_vanhove *g, double *density)
{
    if (!(g->n_total > 0.0))
        return DEM_EINVAL;
    for (size_t k = 0; k < g->n_bins; k++)
        density[k] = g->count[k] / (g->n_total * g->width);
    return DEM_OK;
}

/* Weighted least squares of ln(count) against the bin centre, weights = count (the variance
 * of ln of a Poisson count is about 1/count). */
int dem_vanhove_tail_fit(const struct dem_vanhove *g, double d_min, double min_count,
                         struct dem_vanhove_fit *fit)
{
    memset(fit, 0, sizeof *fit);
    fit->xi = fit->xi_err = NAN;
    if (!(g->n_total > 0.0))
        return DEM_EINVAL;
    double s = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
    size_t k = 0, used = 0;
    while (k < g->n_bins && (k + 0.5) * g->width < d_min)
        k++;
    fit->d_lo = (double)k * g->width;
    for (; k < g->n_bins && g->count[k] >= min_count; k++, used++) {
        const double x = (k + 0.5) * g->width, w = g->count[k];
        const double y = log(g->count[k] / (g->n_total * g->width));
        s += w;
        sx += w * x;
        sy += w * y;
        sxx += w * x * x;
        sxy += w * x * y;
    }
    fit->d_hi = (double)k * g->width;
    fit->n_bins_used = used;
    const double det = s * sxx - sx * sx;
    if (used < 3 || !(det > 0.0))
        return DEM_EINVAL;
    const double slope = (s * sxy - sx * sy) / det;
    fit->log_amplitude = (sxx * sy - sx * sxy) / det;
    if (!(slope < 0.0))
        return DEM_EINVAL;
    fit->xi = -1.0 / slope;
    fit->xi_err = sqrt(s / det) / (slope * slope);
    return DEM_OK;
}

int dem_vanhove_tail_ml(const struct dem_vanhove *g, double d_min, struct dem_vanhove_ml *ml)
{
    memset(ml, 0, sizeof *ml);
    ml->xi = ml->xi_err = NAN;
    if (!g->count || !(g->n_total > 0.0) || !(d_min >= 0.0))
        return DEM_EINVAL;
    size_t k0 = (size_t)ceil(d_min / g->width - 1e-9);
    if (k0 > g->n_bins)
        k0 = g->n_bins;
    ml->d_lo = (double)k0 * g->width;
    const double big_k = (double)(g->n_bins - k0);
    double n_in = 0.0, s = 0.0;
    for (size_t k = k0; k < g->n_bins; k++) {
        n_in += g->count[k];
        s += (double)(k - k0) * g->count[k];
    }
    const double s_all = s + big_k * g->n_over;
    ml->n_tail = n_in + g->n_over;
    if (ml->n_tail < 10.0 || !(n_in > 0.0) || !(s_all > 0.0))
        return DEM_EINVAL;
    const double q = s_all / (n_in + s_all), lq = log(q);
    /* Fisher information of q: n_in / (1 - q)^2 + s_all / q^2 (expected values at the
     * maximum); xi = -w / ln q, dxi/dq = w / (q ln^2 q) */
    const double info = n_in / ((1.0 - q) * (1.0 - q)) + s_all / (q * q);
    ml->xi = -g->width / lq;
    ml->xi_err = g->width / (q * lq * lq) / sqrt(info);
    return DEM_OK;
}
