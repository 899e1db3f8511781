/* stats.c - statistics of one-cycle displacements: the memory function and the non-Gaussian
 * parameter (definitions in dem.h). */
#include <math.h>

#include "dem_analysis.h"

int dem_stats_memory(size_t n, const double *dxp, const double *dyp, const double *dx,
                     const double *dy, const uint8_t *is_included, double *m)
{
    if (!dxp || !dyp || !dx || !dy || !m)
        return DEM_EINVAL;
    double num = 0.0, den = 0.0;
    size_t cnt = 0;
    for (size_t i = 0; i < n; i++) {
        if (is_included && !is_included[i])
            continue;
        num += dxp[i] * dx[i] + dyp[i] * dy[i];
        den += dx[i] * dx[i] + dy[i] * dy[i];
        cnt++;
    }
    if (cnt == 0 || !(den > 0.0))
        return DEM_EINVAL;
    *m = -num / den; /* the 1/cnt of both averages cancels */
    return 0;
}

int dem_stats_alpha2(size_t n, const double *dx, const double *dy, const uint8_t *is_included,
                     double *alpha2)
{
    if (!dx || !dy || !alpha2)
        return DEM_EINVAL;
    double s2 = 0.0, s4 = 0.0;
    size_t cnt = 0;
    for (size_t i = 0; i < n; i++) {
        if (is_included && !is_included[i])
            continue;
        double r2 = dx[i] * dx[i] + dy[i] * dy[i];
        s2 += r2;
        s4 += r2 * r2;
        cnt++;
    }
    if (cnt == 0 || !(s2 > 0.0))
        return DEM_EINVAL;
    double m2 = s2 / (double)cnt, m4 = s4 / (double)cnt;
    *alpha2 = m4 / (2.0 * m2 * m2) - 1.0;
    return 0;
}

int dem_stats_running_mean(size_t n, const double *in, size_t width, double *out)
{
    if (!in || !out || width == 0 || in == out)
        return DEM_EINVAL;
    const size_t before = width / 2, after = width - 1 - before;
    for (size_t t = 0; t < n; t++) {
        out[t] = NAN;
        if (t < before || t + after >= n)
            continue;
        double sum = 0.0;
        for (size_t k = t - before; k <= t + after; k++)
            sum += in[k];
        out[t] = sum / (double)width; /* a NaN inside the window stays NaN */
    }
    return DEM_OK;
}
