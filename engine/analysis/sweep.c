/* sweep.c - the sweep level of the analysis (MODEL.md 6, state diagram): per job the final
 * packing fraction, the compaction rate after the transient and whether phi is stationary; per
 * (mu, Gamma) point the seeds pooled; per mu the characteristic amplitudes Gamma_opt,
 * Gamma_nc, Gamma_C and Gamma_ela, Gamma_C's three cross-checks (the Dx2(1) aging slope, the
 * MSD exponent, D2min over the hires cycles) and whether they agree, and a seed bootstrap of
 * all but Gamma_ela. The rules are in
 * dem_analysis.h and docs/analysis.md. It reads analysis.h5 files (analysis.c) and writes
 * sweep.h5; it never reads a trajectory.
 */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"
#include "dem_h5.h"

int dem_sweep_slope(size_t n, const double *y, size_t from, double *slope, double *err)
{
    *slope = *err = NAN;
    if (!y || from >= n || n - from < 3)
        return DEM_EINVAL;
    const size_t m = n - from;
    double st = 0.0, sp = 0.0;
    for (size_t t = from; t < n; t++) {
        st += (double)t;
        sp += y[t];
    }
    const double mt = st / (double)m, mp = sp / (double)m;
    double num = 0.0, den = 0.0;
    for (size_t t = from; t < n; t++) {
        num += ((double)t - mt) * (y[t] - mp);
        den += ((double)t - mt) * ((double)t - mt);
    }
    const double b = num / den;
    double rss = 0.0;
    for (size_t t = from; t < n; t++) {
        const double e = y[t] - mp - b * ((double)t - mt);
        rss += e * e;
    }
    *slope = b;
    *err = sqrt(rss / (double)(m - 2) / den);
    return DEM_OK;
}

int dem_sweep_phi_final(size_t n, const double *phi, double *phi_f, double *drift)
{
    *phi_f = *drift = NAN;
    if (n == 0 || !phi)
        return DEM_EINVAL;
    const size_t last = (n + 9) / 10; /* ceil(n / 10), at least one frame */
    double sum = 0.0;
    for (size_t t = n - last; t < n; t++)
        sum += phi[t];
    *phi_f = sum / (double)last;
    /* least-squares slope over the last half, times its length in cycles */
    const size_t t0 = n / 2;
    double b, e;
    if (dem_sweep_slope(n, phi, t0, &b, &e) == DEM_OK)
        *drift = b * (double)(n - t0 - 1);
    return DEM_OK;
}

size_t dem_sweep_window(size_t n, double gamma, const struct dem_sweep_rules *r, int *is_cut)
{
    *is_cut = 0;
    if (gamma > 0.0 && isfinite(gamma)) {
        const double c = ceil(r->transient / gamma);
        const size_t need_last = (n + 9) / 10;
        const size_t need =
            r->transient_min_cycles > need_last ? (size_t)r->transient_min_cycles : need_last;
        if (c >= 0.0 && c < (double)n) {
            size_t t = (size_t)c;
            while (t > 0 && (double)(t - 1) * gamma >= r->transient) /* ceil's rounding */
                t--;
            while (t < n && (double)t * gamma < r->transient)
                t++;
            if (n - t >= need) {
                *is_cut = 1;
                return t;
            }
        }
    }
    return n / 2;
}

int dem_sweep_job_phi(size_t n, const double *phi, const struct dem_sweep_rules *r,
                      struct dem_sweep_job *j)
{
    j->phi_0 = j->phi_f = j->phi_drift = j->phi_drift_err = j->rate = j->rate_err = NAN;
    j->n_frames = n;
    j->fit_start = 0;
    j->is_transient_cut = 0;
    if (n == 0 || !phi)
        return DEM_EINVAL;
    double drift_last_half;
    dem_sweep_phi_final(n, phi, &j->phi_f, &drift_last_half);
    j->phi_0 = phi[0];
    const size_t from = dem_sweep_window(n, j->gamma, r, &j->is_transient_cut);
    j->fit_start = from;
    dem_sweep_slope(n, phi, from, &j->rate, &j->rate_err);
    const size_t half = n / 2, d_from = from > half ? from : half;
    double b, e;
    if (dem_sweep_slope(n, phi, d_from, &b, &e) == DEM_OK) {
        j->phi_drift = b * (double)(n - half - 1);
        j->phi_drift_err = e * (double)(n - half - 1);
    }
    return DEM_OK;
}

int dem_sweep_crossing(size_t n, const double *x, const double *y, double level, size_t from,
                       double *x_cross)
{
    *x_cross = NAN;
    for (size_t k = from; k + 1 < n; k++) {
        if (!isfinite(y[k]) || !isfinite(y[k + 1]))
            continue;
        if (y[k] > level && y[k + 1] <= level) {
            *x_cross = x[k] + (x[k + 1] - x[k]) * (y[k] - level) / (y[k] - y[k + 1]);
            return DEM_OK;
        }
    }
    return DEM_EINVAL;
}

int dem_sweep_crossing_up(size_t n, const double *x, const double *y, double level, size_t from,
                          double *x_cross)
{
    *x_cross = NAN;
    for (size_t k = from; k + 1 < n; k++) {
        if (!isfinite(y[k]) || !isfinite(y[k + 1]))
            continue;
        if (y[k] < level && y[k + 1] >= level) {
            *x_cross = x[k] + (x[k + 1] - x[k]) * (level - y[k]) / (y[k + 1] - y[k]);
            return DEM_OK;
        }
    }
    return DEM_EINVAL;
}

int dem_sweep_loglog_slope(size_t n, const double *x, const double *y, double *slope, double *err)
{
    *slope = *err = NAN;
    size_t m = 0;
    double sx = 0.0, sy = 0.0;
    for (size_t k = 0; k < n; k++)
        if (x[k] > 0.0 && y[k] > 0.0 && isfinite(x[k]) && isfinite(y[k])) {
            sx += log(x[k]);
            sy += log(y[k]);
            m++;
        }
    if (m < 3)
        return DEM_EINVAL;
    const double mx = sx / (double)m, my = sy / (double)m;
    double num = 0.0, den = 0.0;
    for (size_t k = 0; k < n; k++)
        if (x[k] > 0.0 && y[k] > 0.0 && isfinite(x[k]) && isfinite(y[k])) {
            num += (log(x[k]) - mx) * (log(y[k]) - my);
            den += (log(x[k]) - mx) * (log(x[k]) - mx);
        }
    if (!(den > 0.0))
        return DEM_EINVAL;
    const double b = num / den;
    double rss = 0.0;
    for (size_t k = 0; k < n; k++)
        if (x[k] > 0.0 && y[k] > 0.0 && isfinite(x[k]) && isfinite(y[k])) {
            const double e = log(y[k]) - my - b * (log(x[k]) - mx);
            rss += e * e;
        }
    *slope = b;
    *err = sqrt(rss / (double)(m - 2) / den);
    return DEM_OK;
}

int dem_sweep_hires_d2min(size_t n, const double *gamma, const double *d2min, double *peak,
                          double *end)
{
    *peak = *end = NAN;
    if (n < 3 || !gamma || !d2min)
        return DEM_EINVAL;
    size_t top = 0;
    for (size_t k = 1; k < n; k++)
        if (gamma[k] > gamma[top])
            top = k;
    if (!isfinite(gamma[top]) || !isfinite(d2min[top]) || !isfinite(d2min[n - 1]) || top == 0)
        return DEM_EINVAL;
    *peak = d2min[top];
    *end = d2min[n - 1];
    return DEM_OK;
}

int dem_sweep_job_aging(size_t n, const double *dx2, struct dem_sweep_job *j)
{
    j->aging_slope = j->aging_slope_err = NAN;
    const size_t from = j->fit_start > 1 ? (size_t)j->fit_start : 1;
    if (!dx2 || from >= n)
        return DEM_EINVAL;
    double *t = malloc((n - from) * sizeof *t);
    if (!t)
        return DEM_ENOMEM;
    for (size_t k = from; k < n; k++)
        t[k - from] = (double)k;
    const int rc =
        dem_sweep_loglog_slope(n - from, t, dx2 + from, &j->aging_slope, &j->aging_slope_err);
    free(t);
    return rc;
}

int dem_sweep_job_msd_alpha(const struct dem_sweep_rules *r, struct dem_sweep_job *j)
{
    j->msd_alpha = j->msd_alpha_err = NAN;
    if (j->n_lags == 0 || !j->lag || !j->msd)
        return DEM_EINVAL;
    double *x = malloc(j->n_lags * sizeof *x);
    if (!x)
        return DEM_ENOMEM;
    for (size_t k = 0; k < j->n_lags; k++) {
        const int ok =
            j->lag[k] >= r->msd_lag_min && (!j->msd_n || j->msd_n[k] >= (double)r->msd_min_origins);
        x[k] = ok ? (double)j->lag[k] : NAN; /* left out by the fit */
    }
    const int rc = dem_sweep_loglog_slope(j->n_lags, x, j->msd, &j->msd_alpha, &j->msd_alpha_err);
    free(x);
    return rc;
}

int dem_sweep_job_d2min(size_t n, const uint64_t *cycle, const double *peak, const double *end,
                        struct dem_sweep_job *j)
{
    j->d2min_peak = j->d2min_end = j->d2min_ratio = j->d2min_ratio_err = NAN;
    j->n_hires_used = 0;
    double sp = 0.0, se = 0.0, sr = 0.0, sr2 = 0.0;
    size_t m = 0;
    for (size_t c = 0; c < n; c++) {
        if (cycle[c] < j->fit_start || !isfinite(peak[c]) || !isfinite(end[c]) || !(peak[c] > 0.0))
            continue;
        const double q = end[c] / peak[c];
        sp += peak[c];
        se += end[c];
        sr += q;
        sr2 += q * q;
        m++;
    }
    j->n_hires_used = m;
    if (m == 0)
        return DEM_EINVAL;
    const double dm = (double)m;
    j->d2min_peak = sp / dm;
    j->d2min_end = se / dm;
    j->d2min_ratio = sr / dm;
    if (m > 1) {
        const double var = (sr2 - sr * sr / dm) / (dm - 1.0);
        j->d2min_ratio_err = sqrt(var > 0.0 ? var : 0.0) / sqrt(dm);
    }
    return DEM_OK;
}

/* The index of the largest phi_f (the first of equal ones; non-finite values skipped). */
static size_t arg_max_phi(size_t n, const struct dem_sweep_point *p)
{
    size_t best = 0;
    for (size_t k = 0; k < n; k++)
        if (isfinite(p[k].phi_f) && (!isfinite(p[best].phi_f) || p[k].phi_f > p[best].phi_f))
            best = k;
    return best;
}

/* Gamma_nc: the rate crossing zero above the point best (g, y: n values of workspace). */
static double nc_of_rate(size_t n, const struct dem_sweep_point *p, size_t best, double *g,
                         double *y)
{
    double x;
    for (size_t k = 0; k < n; k++) {
        g[k] = p[k].gamma;
        y[k] = p[k].rate;
    }
    dem_sweep_crossing(n, g, y, 0.0, best, &x);
    return x;
}

/* opt_delta, opt_drift and is_opt_stationary of s (gamma_opt at index best) */
static void opt_stationarity(size_t n, const struct dem_sweep_point *p, size_t best,
                             const struct dem_sweep_rules *r, struct dem_sweep_state *s)
{
    double nb = -INFINITY, drift = fabs(p[best].phi_drift);
    for (size_t k = best > 0 ? best - 1 : 0; k <= best + 1 && k < n; k++) {
        if (k == best)
            continue;
        if (p[k].phi_f > nb)
            nb = p[k].phi_f;
        const double d = fabs(p[k].phi_drift);
        if (!isnan(drift) && (isnan(d) || d > drift)) /* an undefined drift decides nothing */
            drift = d;
    }
    s->opt_delta = n > 1 ? p[best].phi_f - nb : NAN;
    s->opt_drift = drift;
    s->is_opt_stationary = s->opt_drift < r->stationary_fraction * s->opt_delta;
}

static const struct dem_sweep_state state_nan = {.gamma_opt = NAN,
                                                 .gamma_nc = NAN,
                                                 .gamma_c = NAN,
                                                 .gamma_ela = NAN,
                                                 .phi_0 = NAN,
                                                 .gamma_c_lo = NAN,
                                                 .gamma_c_hi = NAN,
                                                 .gamma_c_no_rattlers = NAN,
                                                 .gamma_nc_phi0 = NAN,
                                                 .opt_delta = NAN,
                                                 .opt_drift = NAN,
                                                 .gamma_opt_p025 = NAN,
                                                 .gamma_opt_p16 = NAN,
                                                 .gamma_opt_p84 = NAN,
                                                 .gamma_opt_p975 = NAN,
                                                 .gamma_opt_defined = NAN,
                                                 .gamma_nc_p025 = NAN,
                                                 .gamma_nc_p16 = NAN,
                                                 .gamma_nc_p84 = NAN,
                                                 .gamma_nc_p975 = NAN,
                                                 .gamma_nc_defined = NAN,
                                                 .gamma_c_aging = NAN,
                                                 .gamma_c_aging_lo = NAN,
                                                 .gamma_c_aging_hi = NAN,
                                                 .gamma_c_msd = NAN,
                                                 .gamma_c_msd_lo = NAN,
                                                 .gamma_c_msd_hi = NAN,
                                                 .gamma_c_d2min = NAN,
                                                 .gamma_c_d2min_lo = NAN,
                                                 .gamma_c_d2min_hi = NAN,
                                                 .gamma_c_p025 = NAN,
                                                 .gamma_c_p16 = NAN,
                                                 .gamma_c_p84 = NAN,
                                                 .gamma_c_p975 = NAN,
                                                 .gamma_c_defined = NAN,
                                                 .gamma_c_aging_p025 = NAN,
                                                 .gamma_c_aging_p16 = NAN,
                                                 .gamma_c_aging_p84 = NAN,
                                                 .gamma_c_aging_p975 = NAN,
                                                 .gamma_c_aging_defined = NAN,
                                                 .gamma_c_msd_p025 = NAN,
                                                 .gamma_c_msd_p16 = NAN,
                                                 .gamma_c_msd_p84 = NAN,
                                                 .gamma_c_msd_p975 = NAN,
                                                 .gamma_c_msd_defined = NAN,
                                                 .gamma_c_d2min_p025 = NAN,
                                                 .gamma_c_d2min_p16 = NAN,
                                                 .gamma_c_d2min_p84 = NAN,
                                                 .gamma_c_d2min_p975 = NAN,
                                                 .gamma_c_d2min_defined = NAN,
                                                 .gamma_c_agree_lo = NAN,
                                                 .gamma_c_agree_hi = NAN,
                                                 .gamma_c_agree = -1};

/* A rising curve v (errors e) of the n points at g[] through level: out[0] its crossing,
 * out[1] that of v + e (crosses first), out[2] that of v - e; w: n values of workspace. */
static void cross_up3(size_t n, const double *g, const double *v, const double *e, double level,
                      double *w, double out[3])
{
    dem_sweep_crossing_up(n, g, v, level, 0, &out[0]);
    for (size_t k = 0; k < n; k++)
        w[k] = v[k] + e[k];
    dem_sweep_crossing_up(n, g, w, level, 0, &out[1]);
    for (size_t k = 0; k < n; k++)
        w[k] = v[k] - e[k];
    dem_sweep_crossing_up(n, g, w, level, 0, &out[2]);
}

/* The three cross-checks of Gamma_C of the points p into s (g: their Gamma; v, e, w: n values
 * of workspace each). */
static void cross_checks(size_t n, const struct dem_sweep_point *p, const double *g,
                         const struct dem_sweep_rules *r, double *v, double *e, double *w,
                         struct dem_sweep_state *s)
{
    double out[3];
    for (size_t k = 0; k < n; k++) {
        v[k] = p[k].aging_slope;
        e[k] = p[k].aging_slope_err;
    }
    cross_up3(n, g, v, e, r->aging_slope, w, out);
    s->gamma_c_aging = out[0];
    s->gamma_c_aging_lo = out[1];
    s->gamma_c_aging_hi = out[2];
    for (size_t k = 0; k < n; k++) {
        v[k] = p[k].msd_alpha;
        e[k] = p[k].msd_alpha_err;
    }
    cross_up3(n, g, v, e, r->msd_alpha, w, out);
    s->gamma_c_msd = out[0];
    s->gamma_c_msd_lo = out[1];
    s->gamma_c_msd_hi = out[2];
    s->d2min_n_points = 0;
    for (size_t k = 0; k < n; k++) {
        v[k] = p[k].d2min_ratio;
        e[k] = p[k].d2min_ratio_err;
        s->d2min_n_points += isfinite(v[k]) ? 1 : 0;
    }
    cross_up3(n, g, v, e, r->d2min_ratio, w, out);
    s->gamma_c_d2min = out[0];
    s->gamma_c_d2min_lo = out[1];
    s->gamma_c_d2min_hi = out[2];
}

int dem_sweep_state(size_t n, const struct dem_sweep_point *p, const struct dem_sweep_rules *r,
                    struct dem_sweep_state *s)
{
    *s = state_nan;
    if (n == 0)
        return DEM_EINVAL;
    double *g = malloc(n * sizeof *g), *y = malloc(n * sizeof *y), *xi = malloc(n * sizeof *xi);
    if (!g || !y || !xi) {
        free(g);
        free(y);
        free(xi);
        return DEM_ENOMEM;
    }
    s->mu = p[0].mu;
    double phi0 = 0.0;
    s->n_seeds_min = p[0].n_jobs;
    for (size_t k = 0; k < n; k++) {
        g[k] = p[k].gamma;
        xi[k] = p[k].xi;
        phi0 += p[k].phi_0 / (double)n;
        if (p[k].n_jobs < s->n_seeds_min)
            s->n_seeds_min = p[k].n_jobs;
    }
    const size_t best = arg_max_phi(n, p);
    s->phi_0 = phi0;
    s->gamma_opt = g[best];
    s->is_opt_at_edge = best == 0 || best == n - 1;
    opt_stationarity(n, p, best, r, s);
    for (size_t k = 0; k < n; k++)
        y[k] = p[k].phi_f - phi0;
    dem_sweep_crossing(n, g, y, 0.0, best, &s->gamma_nc_phi0);
    s->gamma_nc = nc_of_rate(n, p, best, g, y);
    dem_sweep_crossing(n, g, xi, r->xi_crossover, 0, &s->gamma_c);
    /* its uncertainty: where xi -+ one standard error crosses (xi falls with Gamma: the lower
     * curve crosses first) */
    for (size_t k = 0; k < n; k++)
        xi[k] = p[k].xi - p[k].xi_err;
    dem_sweep_crossing(n, g, xi, r->xi_crossover, 0, &s->gamma_c_lo);
    for (size_t k = 0; k < n; k++)
        xi[k] = p[k].xi + p[k].xi_err;
    dem_sweep_crossing(n, g, xi, r->xi_crossover, 0, &s->gamma_c_hi);
    for (size_t k = 0; k < n; k++)
        xi[k] = p[k].xi_no_rattlers;
    dem_sweep_crossing(n, g, xi, r->xi_crossover, 0, &s->gamma_c_no_rattlers);
    for (size_t k = 0; k < n && p[k].msd_ratio < r->caged_ratio; k++)
        s->gamma_ela = g[k];
    double *w = malloc(n * sizeof *w);
    if (w)
        cross_checks(n, p, g, r, xi, y, w, s);
    free(w);
    free(g);
    free(y);
    free(xi);
    return w ? DEM_OK : DEM_ENOMEM;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The q-quantile (0 <= q <= 1) of the finite values of v[0 .. n - 1] (sorted in place, NaN
 * last), linearly interpolated between order statistics (numpy's default); *defined the
 * fraction of finite values. */
static void quantiles(size_t n, double *v, const double *q, double *out, size_t n_q,
                      double *defined)
{
    size_t m = 0;
    for (size_t k = 0; k < n; k++)
        if (isfinite(v[k]))
            v[m++] = v[k];
    qsort(v, m, sizeof *v, cmp_double);
    *defined = n ? (double)m / (double)n : NAN;
    for (size_t c = 0; c < n_q; c++) {
        if (m == 0) {
            out[c] = NAN;
            continue;
        }
        const double h = q[c] * (double)(m - 1);
        const size_t lo = (size_t)floor(h), hi = lo + 1 < m ? lo + 1 : lo;
        out[c] = v[lo] + (h - (double)lo) * (v[hi] - v[lo]);
    }
}

/* The mean of the finite values among v[0 .. m - 1] (NaN if none). */
static double mean_finite(size_t m, const double *v)
{
    double sum = 0.0;
    size_t c = 0;
    for (size_t k = 0; k < m; k++)
        if (isfinite(v[k])) {
            sum += v[k];
            c++;
        }
    return c ? sum / (double)c : NAN;
}

/* the seed bootstrap's arrays: replicate values of the six amplitudes, and workspace */
enum { B_OPT, B_NC, B_C, B_AGING, B_MSD, B_D2MIN, B_N };
struct boot_work {
    struct dem_sweep_point *q;
    double *g, *y, *w, *d2, *count;
    double *rep[B_N];
};

static void boot_free(struct boot_work *b)
{
    free(b->q);
    free(b->g);
    free(b->y);
    free(b->w);
    free(b->d2);
    free(b->count);
    for (int k = 0; k < B_N; k++)
        free(b->rep[k]);
}

/* One replicate's point k: means of the drawn seeds idx[0 .. m - 1] (jobs of the point at
 * j), their G_s counts summed and the tail estimator again. */
static void boot_point(const struct dem_sweep_job *j, const size_t *idx, size_t m,
                       struct boot_work *b, struct dem_sweep_point *q)
{
    double pf = 0.0, rate = 0.0, aging = 0.0, alpha = 0.0;
    struct dem_vanhove g = {.n_bins = j[0].gs_bins, .width = j[0].gs_width, .count = b->count};
    memset(b->count, 0, g.n_bins * sizeof *b->count);
    for (size_t d = 0; d < m; d++) {
        const struct dem_sweep_job *x = &j[idx[d]];
        pf += x->phi_f / (double)m;
        rate += x->rate / (double)m;
        aging += x->aging_slope / (double)m;
        alpha += x->msd_alpha / (double)m;
        b->d2[d] = x->d2min_ratio;
        for (size_t c = 0; x->gs_count && c < g.n_bins; c++)
            g.count[c] += x->gs_count[c];
        g.n_total += x->gs_total;
        g.n_over += x->gs_over;
    }
    q->phi_f = pf;
    q->rate = rate;
    q->aging_slope = aging;
    q->msd_alpha = alpha;
    q->d2min_ratio = mean_finite(m, b->d2);
    struct dem_vanhove_ml tail;
    dem_vanhove_tail_ml(&g, DEM_ANALYSIS_ML_D_MIN, &tail);
    q->xi = tail.xi;
}

/* The percentiles of replicate values v into out[0 .. 4] (p025, p16, p84, p975, defined). */
static void boot_summary(size_t nb, double *v, double *p025, double *p16, double *p84, double *p975,
                         double *defined)
{
    static const double qs[4] = {0.025, 0.16, 0.84, 0.975};
    double out[4];
    quantiles(nb, v, qs, out, 4, defined);
    *p025 = out[0];
    *p16 = out[1];
    *p84 = out[2];
    *p975 = out[3];
}

int dem_sweep_bootstrap(size_t n, const struct dem_sweep_point *p, const struct dem_sweep_job *jobs,
                        const struct dem_sweep_rules *r, struct dem_sweep_state *s)
{
    s->is_boot = 0;
    if (n == 0)
        return DEM_EINVAL;
    s->n_seeds_min = p[0].n_jobs;
    size_t m_max = 1, bins_max = 1;
    for (size_t k = 0, off = 0; k < n; off += p[k].n_jobs, k++) {
        if (p[k].n_jobs < s->n_seeds_min)
            s->n_seeds_min = p[k].n_jobs;
        m_max = p[k].n_jobs > m_max ? p[k].n_jobs : m_max;
        if (p[k].n_jobs && jobs[off].gs_bins > bins_max)
            bins_max = jobs[off].gs_bins;
    }
    if (s->n_seeds_min < 2 || r->boot_replicates == 0)
        return DEM_OK;
    const size_t nb = (size_t)r->boot_replicates;
    struct boot_work b = {.q = malloc(n * sizeof *b.q),
                          .g = malloc(n * sizeof *b.g),
                          .y = malloc(n * sizeof *b.y),
                          .w = malloc(n * sizeof *b.w),
                          .d2 = malloc(m_max * sizeof *b.d2),
                          .count = malloc(bins_max * sizeof *b.count)};
    size_t *idx = malloc(m_max * sizeof *idx);
    int ok = b.q && b.g && b.y && b.w && b.d2 && b.count && idx;
    for (int k = 0; k < B_N; k++)
        ok &= (b.rep[k] = malloc(nb * sizeof *b.rep[k])) != NULL;
    if (!ok) {
        boot_free(&b);
        free(idx);
        return DEM_ENOMEM;
    }
    memcpy(b.q, p, n * sizeof *b.q);
    struct dem_rng rng;
    dem_rng_seed(&rng, r->boot_seed);
    for (size_t k = 0; k < n; k++)
        b.g[k] = p[k].gamma;
    for (size_t rep = 0; rep < nb; rep++) {
        size_t off = 0;
        for (size_t k = 0; k < n; k++) {
            const size_t m = p[k].n_jobs;
            for (size_t d = 0; d < m; d++) {
                size_t i = (size_t)(dem_rng_uniform(&rng) * (double)m);
                idx[d] = i < m ? i : m - 1;
            }
            boot_point(jobs + off, idx, m, &b, &b.q[k]);
            off += m;
        }
        const size_t best = arg_max_phi(n, b.q);
        b.rep[B_OPT][rep] = isfinite(b.q[best].phi_f) ? b.q[best].gamma : NAN;
        b.rep[B_NC][rep] = nc_of_rate(n, b.q, best, b.g, b.y);
        for (size_t k = 0; k < n; k++)
            b.y[k] = b.q[k].xi;
        dem_sweep_crossing(n, b.g, b.y, r->xi_crossover, 0, &b.rep[B_C][rep]);
        for (size_t k = 0; k < n; k++)
            b.y[k] = b.q[k].aging_slope;
        dem_sweep_crossing_up(n, b.g, b.y, r->aging_slope, 0, &b.rep[B_AGING][rep]);
        for (size_t k = 0; k < n; k++)
            b.y[k] = b.q[k].msd_alpha;
        dem_sweep_crossing_up(n, b.g, b.y, r->msd_alpha, 0, &b.rep[B_MSD][rep]);
        for (size_t k = 0; k < n; k++)
            b.y[k] = b.q[k].d2min_ratio;
        dem_sweep_crossing_up(n, b.g, b.y, r->d2min_ratio, 0, &b.rep[B_D2MIN][rep]);
    }
    boot_summary(nb, b.rep[B_OPT], &s->gamma_opt_p025, &s->gamma_opt_p16, &s->gamma_opt_p84,
                 &s->gamma_opt_p975, &s->gamma_opt_defined);
    boot_summary(nb, b.rep[B_NC], &s->gamma_nc_p025, &s->gamma_nc_p16, &s->gamma_nc_p84,
                 &s->gamma_nc_p975, &s->gamma_nc_defined);
    boot_summary(nb, b.rep[B_C], &s->gamma_c_p025, &s->gamma_c_p16, &s->gamma_c_p84,
                 &s->gamma_c_p975, &s->gamma_c_defined);
    boot_summary(nb, b.rep[B_AGING], &s->gamma_c_aging_p025, &s->gamma_c_aging_p16,
                 &s->gamma_c_aging_p84, &s->gamma_c_aging_p975, &s->gamma_c_aging_defined);
    boot_summary(nb, b.rep[B_MSD], &s->gamma_c_msd_p025, &s->gamma_c_msd_p16, &s->gamma_c_msd_p84,
                 &s->gamma_c_msd_p975, &s->gamma_c_msd_defined);
    boot_summary(nb, b.rep[B_D2MIN], &s->gamma_c_d2min_p025, &s->gamma_c_d2min_p16,
                 &s->gamma_c_d2min_p84, &s->gamma_c_d2min_p975, &s->gamma_c_d2min_defined);
    s->is_boot = 1;
    boot_free(&b);
    free(idx);
    return DEM_OK;
}

/* The interval of one estimate for dem_sweep_agree: [lo, hi] with NaN ends unbounded,
 * widened to hold the estimate x. */
static void interval(double x, double lo, double hi, double *a, double *b)
{
    *a = isfinite(lo) ? (lo < x ? lo : x) : -INFINITY;
    *b = isfinite(hi) ? (hi > x ? hi : x) : INFINITY;
}

void dem_sweep_agree(struct dem_sweep_state *s)
{
    const double est[4] = {s->gamma_c, s->gamma_c_aging, s->gamma_c_msd, s->gamma_c_d2min};
    const double lo[2][4] = {
        {s->gamma_c_lo, s->gamma_c_aging_lo, s->gamma_c_msd_lo, s->gamma_c_d2min_lo},
        {s->gamma_c_p16, s->gamma_c_aging_p16, s->gamma_c_msd_p16, s->gamma_c_d2min_p16}};
    const double hi[2][4] = {
        {s->gamma_c_hi, s->gamma_c_aging_hi, s->gamma_c_msd_hi, s->gamma_c_d2min_hi},
        {s->gamma_c_p84, s->gamma_c_aging_p84, s->gamma_c_msd_p84, s->gamma_c_d2min_p84}};
    const int src = s->is_boot ? 1 : 0;
    double a_max = -INFINITY, b_min = INFINITY;
    s->gamma_c_n_defined = 0;
    for (int k = 0; k < 4; k++) {
        if (!isfinite(est[k]))
            continue;
        double a, b;
        interval(est[k], lo[src][k], hi[src][k], &a, &b);
        a_max = a > a_max ? a : a_max;
        b_min = b < b_min ? b : b_min;
        s->gamma_c_n_defined++;
    }
    if (s->gamma_c_n_defined < 2) {
        s->gamma_c_agree = -1;
        s->gamma_c_agree_lo = s->gamma_c_agree_hi = NAN;
        return;
    }
    s->gamma_c_agree = a_max <= b_min;
    s->gamma_c_agree_lo = s->gamma_c_agree ? a_max : NAN;
    s->gamma_c_agree_hi = s->gamma_c_agree ? b_min : NAN;
}

void dem_sweep_rules_defaults(struct dem_sweep_rules *r)
{
    *r = (struct dem_sweep_rules){.stationary_drift = 1e-4,
                                  .stationary_z = 2.0,
                                  .stationary_fraction = 0.25,
                                  .transient = 20.0,
                                  .transient_min_cycles = 10,
                                  .xi_crossover = 1.58,
                                  .caged_ratio = 2.0,
                                  .lag_short = 10,
                                  .lag_long = 100,
                                  .boot_replicates = 2000,
                                  .boot_seed = 20,
                                  .aging_slope = -0.05,
                                  .msd_alpha = 0.9,
                                  .msd_lag_min = 10,
                                  .msd_min_origins = 3,
                                  .d2min_ratio = 1.0};
}

/* ---- one job's analysis.h5 --------------------------------------------------------- */

void dem_sweep_job_release(struct dem_sweep_job *j)
{
    free(j->gs_count);
    free(j->gs_count_nr);
    j->gs_count_nr = NULL;
    free(j->msd);
    free(j->msd_n);
    free(j->lag);
    j->gs_count = j->msd = j->msd_n = NULL;
    j->lag = NULL;
}

/* A rank-1 dataset into a new array (NULL on failure, *rc says why) of its length *n: elem
 * bytes per value of type. */
static void *read_column(struct dem_h5 *h, const char *name, hid_t type, size_t elem, size_t *n,
                         int *rc)
{
    *rc = dem_h5_rows(h, name, n);
    void *out = *rc ? NULL : calloc(*n + 1, elem);
    if (!*rc && !out)
        *rc = DEM_ENOMEM;
    if (!*rc)
        *rc = dem_h5_read(h, name, type, *n, 0, out);
    if (*rc) {
        free(out);
        out = NULL;
    }
    return out;
}

static int read_vanhove(struct dem_h5 *h, struct dem_sweep_job *j)
{
    int rc;
    j->gs_count =
        read_column(h, "/vanhove/count", H5T_NATIVE_DOUBLE, sizeof(double), &j->gs_bins, &rc);
    if (!rc)
        rc = dem_h5_get_double(h, "/vanhove", "bin_width", &j->gs_width);
    if (!rc)
        rc = dem_h5_get_double(h, "/vanhove", "n_total", &j->gs_total);
    if (!rc)
        rc = dem_h5_get_double(h, "/vanhove", "n_over", &j->gs_over);
    /* without rattlers: since engine 0.3.0 */
    if (!rc && H5Lexists(h->file, "/vanhove/count_no_rattlers", h->lapl) > 0) {
        size_t nb;
        j->gs_count_nr = read_column(h, "/vanhove/count_no_rattlers", H5T_NATIVE_DOUBLE,
                                     sizeof(double), &nb, &rc);
        if (!rc && nb != j->gs_bins)
            rc = DEM_EFORMAT;
        if (!rc)
            rc = dem_h5_get_double(h, "/vanhove", "n_total_no_rattlers", &j->gs_total_nr);
        if (!rc)
            rc = dem_h5_get_double(h, "/vanhove", "n_over_no_rattlers", &j->gs_over_nr);
    }
    return rc;
}

static int read_msd(struct dem_h5 *h, struct dem_sweep_job *j)
{
    size_t n_msd;
    int rc;
    j->lag = read_column(h, "/msd/lag", H5T_NATIVE_UINT64, sizeof(uint64_t), &j->n_lags, &rc);
    if (!rc)
        j->msd =
            read_column(h, "/msd/stationary_mean", H5T_NATIVE_DOUBLE, sizeof(double), &n_msd, &rc);
    if (!rc && n_msd != j->n_lags)
        rc = DEM_EFORMAT;
    if (!rc && H5Lexists(h->file, "/msd/stationary_n_origins", H5P_DEFAULT) > 0) {
        uint64_t *no = read_column(h, "/msd/stationary_n_origins", H5T_NATIVE_UINT64,
                                   sizeof(uint64_t), &n_msd, &rc);
        if (!rc && n_msd != j->n_lags)
            rc = DEM_EFORMAT;
        if (!rc && !(j->msd_n = calloc(j->n_lags + 1, sizeof *j->msd_n)))
            rc = DEM_ENOMEM;
        for (size_t k = 0; !rc && k < j->n_lags; k++)
            j->msd_n[k] = (double)no[k];
        free(no);
    }
    return rc;
}

/* The hires cycles of /d2min (analysis.c: groups cCCCCCC with @cycle, gamma, d2min) into
 * the job's D2min numbers (dem_sweep_job_d2min); a file without them leaves those NaN. */
static int read_d2min(struct dem_h5 *h, struct dem_sweep_job *j)
{
    j->d2min_peak = j->d2min_end = j->d2min_ratio = j->d2min_ratio_err = NAN;
    j->n_hires_used = 0;
    H5G_info_t info;
    if (H5Lexists(h->file, "/d2min", H5P_DEFAULT) <= 0 ||
        H5Gget_info_by_name(h->file, "/d2min", &info, H5P_DEFAULT) < 0 || info.nlinks == 0)
        return DEM_OK;
    const size_t nc = (size_t)info.nlinks;
    uint64_t *cycle = calloc(nc, sizeof *cycle);
    double *peak = calloc(nc, sizeof *peak), *end = calloc(nc, sizeof *end);
    int rc = cycle && peak && end ? DEM_OK : DEM_ENOMEM;
    for (size_t c = 0; !rc && c < nc; c++) {
        char name[64], path[96];
        if (H5Lget_name_by_idx(h->file, "/d2min", H5_INDEX_NAME, H5_ITER_INC, (hsize_t)c, name,
                               sizeof name, H5P_DEFAULT) < 0) {
            rc = DEM_EFORMAT;
            break;
        }
        snprintf(path, sizeof path, "/d2min/%s", name);
        rc = dem_h5_get_u64(h, path, "cycle", &cycle[c]);
        size_t ng = 0, nd = 0;
        double *g = NULL, *d = NULL;
        snprintf(path, sizeof path, "/d2min/%s/gamma", name);
        if (!rc)
            g = read_column(h, path, H5T_NATIVE_DOUBLE, sizeof(double), &ng, &rc);
        snprintf(path, sizeof path, "/d2min/%s/d2min", name);
        if (!rc)
            d = read_column(h, path, H5T_NATIVE_DOUBLE, sizeof(double), &nd, &rc);
        if (!rc && ng != nd)
            rc = DEM_EFORMAT;
        if (!rc)
            dem_sweep_hires_d2min(ng, g, d, &peak[c], &end[c]); /* NaN if unusable */
        free(g);
        free(d);
    }
    if (!rc)
        dem_sweep_job_d2min(nc, cycle, peak, end, j);
    free(cycle);
    free(peak);
    free(end);
    return rc;
}

/* The series /cycles/NAME, which must have n values, into a new array. */
static int read_series(struct dem_h5 *h, const char *name, size_t n, double **out)
{
    size_t m;
    int rc;
    *out = read_column(h, name, H5T_NATIVE_DOUBLE, sizeof(double), &m, &rc);
    return !rc && m != n ? DEM_EFORMAT : rc;
}

static double mean_last(const double *v, size_t n)
{
    const size_t last = (n + 9) / 10;
    double sum = 0.0;
    size_t c = 0;
    for (size_t t = n - last; t < n; t++)
        if (isfinite(v[t])) {
            sum += v[t];
            c++;
        }
    return c ? sum / (double)c : NAN;
}

int dem_sweep_read_job(const char *path, const struct dem_sweep_rules *r, struct dem_sweep_job *j,
                       char *errmsg, size_t size)
{
    memset(j, 0, sizeof *j);
    errmsg[0] = '\0';
    struct dem_h5 h;
    int rc = dem_h5_open(&h, path, errmsg, size);
    if (rc)
        return rc;
    char fmt[64] = "";
    uint64_t nf = 0;
    rc = dem_h5_get_string(&h, "/demq", "format", fmt, sizeof fmt);
    if (!rc && strcmp(fmt, "demq-analysis")) {
        snprintf(errmsg, size, "'%.400s': not an analysis file", path);
        rc = DEM_EFORMAT;
    }
    if (!rc)
        rc = dem_h5_get_u64(&h, "/demq", "n_frames", &nf);
    if (!rc)
        rc = dem_h5_get_double(&h, "/parameters", "mu", &j->mu);
    if (!rc)
        rc = dem_h5_get_double(&h, "/parameters", "gamma", &j->gamma);
    if (!rc)
        rc = dem_h5_get_double(&h, "/parameters", "seed", &j->seed);
    if (!rc)
        rc = dem_h5_get_double(&h, "/clustering", "late_mean", &j->cluster_late);
    double *phi = NULL, *dx2 = NULL, *dx2_s15 = NULL;
    if (!rc && nf == 0) {
        snprintf(errmsg, size, "'%.400s': no frames", path);
        rc = DEM_EFORMAT;
    }
    if (!rc)
        rc = read_series(&h, "/cycles/phi", (size_t)nf, &phi);
    if (!rc)
        rc = read_series(&h, "/cycles/dx2", (size_t)nf, &dx2);
    if (!rc)
        rc = read_series(&h, "/cycles/dx2_s15", (size_t)nf, &dx2_s15);
    if (!rc)
        rc = read_vanhove(&h, j);
    if (!rc)
        rc = read_msd(&h, j);
    if (!rc) {
        dem_sweep_job_phi((size_t)nf, phi, r, j);
        j->dx2_late = mean_last(dx2, (size_t)nf);
        /* the paper's smoothed Dx2(1) (Fig. 2(c), 15 cycles): one cycle's value at small N
         * varies by factors of 10 - 100 from cycle to cycle, and the mean of its logarithms
         * would weigh the quiet cycles (docs/analysis.md) */
        if (dem_sweep_job_aging((size_t)nf, dx2_s15, j) == DEM_ENOMEM ||
            dem_sweep_job_msd_alpha(r, j) == DEM_ENOMEM)
            rc = DEM_ENOMEM;
    }
    if (!rc)
        rc = read_d2min(&h, j);
    free(phi);
    free(dx2);
    free(dx2_s15);
    int rc_close = dem_h5_close(&h);
    if (!rc)
        rc = rc_close;
    if (rc == DEM_ENOMEM)
        snprintf(errmsg, size, "out of memory");
    else if (rc == DEM_EFORMAT && !errmsg[0])
        snprintf(errmsg, size, "'%.400s': arrays of inconsistent lengths", path);
    if (rc)
        dem_sweep_job_release(j);
    return rc;
}

/* ---- pooling the seeds of one point ------------------------------------------------- */

static double msd_at(const struct dem_sweep_job *j, uint64_t lag)
{
    for (size_t k = 0; k < j->n_lags; k++)
        if (j->lag[k] == lag)
            return j->msd[k];
    return NAN;
}

/* The mean over the k of v(k) and the standard error of that mean (one value: err1). */
static void mean_err(size_t n, const double *v, double err1, double *mean, double *err)
{
    double sum = 0.0, s2 = 0.0;
    for (size_t k = 0; k < n; k++)
        sum += v[k];
    const double dn = (double)n, m = n ? sum / dn : NAN;
    for (size_t k = 0; k < n; k++)
        s2 += (v[k] - m) * (v[k] - m);
    *mean = m;
    *err = n > 1 ? sqrt(s2 / (dn - 1.0) / dn) : n == 1 ? err1 : NAN;
}

/* The cross-check numbers of a point (dem_sweep_point). */
static void pool_checks(size_t n, const struct dem_sweep_job *const *jobs,
                        struct dem_sweep_point *p)
{
    double v[64];
    p->aging_slope = p->aging_slope_err = p->msd_alpha = p->msd_alpha_err = NAN;
    p->d2min_peak = p->d2min_end = p->d2min_ratio = p->d2min_ratio_err = NAN;
    p->d2min_n_jobs = 0;
    double *buf = n > 64 ? malloc(n * sizeof *buf) : v;
    if (!buf)
        return;
    for (size_t k = 0; k < n; k++)
        buf[k] = jobs[k]->aging_slope;
    mean_err(n, buf, jobs[0]->aging_slope_err, &p->aging_slope, &p->aging_slope_err);
    for (size_t k = 0; k < n; k++)
        buf[k] = jobs[k]->msd_alpha;
    mean_err(n, buf, jobs[0]->msd_alpha_err, &p->msd_alpha, &p->msd_alpha_err);
    size_t m = 0, one = 0;
    double sp = 0.0, se = 0.0;
    for (size_t k = 0; k < n; k++)
        if (isfinite(jobs[k]->d2min_ratio)) {
            buf[m++] = jobs[k]->d2min_ratio;
            sp += jobs[k]->d2min_peak;
            se += jobs[k]->d2min_end;
            one = k;
        }
    p->d2min_n_jobs = m;
    if (m) {
        mean_err(m, buf, jobs[one]->d2min_ratio_err, &p->d2min_ratio, &p->d2min_ratio_err);
        p->d2min_peak = sp / (double)m;
        p->d2min_end = se / (double)m;
    }
    if (buf != v)
        free(buf);
}

int dem_sweep_pool(size_t n, const struct dem_sweep_job *const *jobs,
                   const struct dem_sweep_rules *r, struct dem_sweep_point *p)
{
    memset(p, 0, sizeof *p);
    if (n == 0)
        return DEM_EINVAL;
    p->mu = jobs[0]->mu;
    p->gamma = jobs[0]->gamma;
    p->n_jobs = n;
    p->is_stationary = 1;
    p->is_transient_cut = 1;
    double ms = 0.0, ml = 0.0;
    struct dem_vanhove g, gr;
    int rc = dem_vanhove_init(&g, jobs[0]->gs_bins, jobs[0]->gs_width);
    if (!rc && (rc = dem_vanhove_init(&gr, jobs[0]->gs_bins, jobs[0]->gs_width)) != 0)
        dem_vanhove_release(&g);
    if (rc)
        return rc;
    int has_nr = 1;
    for (size_t k = 0; k < n; k++) {
        const struct dem_sweep_job *j = jobs[k];
        p->phi_0 += j->phi_0 / (double)n;
        p->phi_f += j->phi_f / (double)n;
        p->phi_drift += j->phi_drift / (double)n;
        p->cluster_late += j->cluster_late / (double)n;
        p->dx2_late += j->dx2_late / (double)n;
        p->rate += j->rate / (double)n;
        p->fit_start += (double)j->fit_start / (double)n;
        p->is_stationary &=
            fabs(j->phi_drift) + r->stationary_z * j->phi_drift_err < r->stationary_drift;
        p->is_transient_cut &= j->is_transient_cut;
        ms += msd_at(j, r->lag_short) / (double)n;
        ml += msd_at(j, r->lag_long) / (double)n;
        if (j->gs_bins != g.n_bins || j->gs_width != g.width) {
            dem_vanhove_release(&g);
            dem_vanhove_release(&gr);
            return DEM_EINVAL;
        }
        for (size_t b = 0; b < g.n_bins; b++)
            g.count[b] += j->gs_count[b];
        g.n_total += j->gs_total;
        g.n_over += j->gs_over;
        has_nr &= j->gs_count_nr != NULL;
        for (size_t b = 0; j->gs_count_nr && b < g.n_bins; b++)
            gr.count[b] += j->gs_count_nr[b];
        gr.n_total += j->gs_total_nr;
        gr.n_over += j->gs_over_nr;
    }
    /* standard errors of the means over seeds (one seed: none for phi_f, the fit's for the
     * rate) */
    double pf2 = 0.0, rate2 = 0.0;
    for (size_t k = 0; k < n; k++) {
        pf2 += (jobs[k]->phi_f - p->phi_f) * (jobs[k]->phi_f - p->phi_f);
        rate2 += (jobs[k]->rate - p->rate) * (jobs[k]->rate - p->rate);
    }
    const double dn = (double)n;
    p->phi_f_err = n > 1 ? sqrt(pf2 / (dn - 1.0) / dn) : NAN;
    p->rate_err = n > 1 ? sqrt(rate2 / (dn - 1.0) / dn) : jobs[0]->rate_err;
    pool_checks(n, jobs, p);
    p->msd_short = ms;
    p->msd_long = ml;
    p->msd_ratio = ml / ms;
    struct dem_vanhove_fit fit;
    dem_vanhove_tail_fit(&g, 1.0, 10.0, &fit);
    p->xi_lsq = fit.xi;
    struct dem_vanhove_ml tail;
    dem_vanhove_tail_ml(&g, DEM_ANALYSIS_ML_D_MIN, &tail);
    p->xi = tail.xi;
    p->xi_err = tail.xi_err;
    dem_vanhove_tail_ml(&gr, DEM_ANALYSIS_ML_D_MIN, &tail);
    p->xi_no_rattlers = has_nr ? tail.xi : NAN;
    p->xi_no_rattlers_err = has_nr ? tail.xi_err : NAN;
    p->gs_total = g.n_total;
    dem_vanhove_release(&g);
    dem_vanhove_release(&gr);
    return DEM_OK;
}

/* ---- sweep.h5 and the CSV files (schema/analysis.md) -------------------------------- */

struct point_col {
    const char *name;
    size_t offset;
};
#define PCOL(f)                                                                                    \
    {                                                                                              \
#f, offsetof(struct dem_sweep_point, f)                                                    \
    }
static const struct point_col point_cols[] = {
    PCOL(mu),
    PCOL(gamma),
    PCOL(phi_0),
    PCOL(phi_f),
    PCOL(phi_drift),
    PCOL(xi),
    PCOL(xi_err),
    PCOL(msd_short),
    PCOL(msd_long),
    PCOL(msd_ratio),
    PCOL(cluster_late),
    PCOL(dx2_late),
    PCOL(gs_total),
    PCOL(xi_lsq),
    PCOL(xi_no_rattlers),
    PCOL(xi_no_rattlers_err),
    PCOL(phi_f_err),
    PCOL(rate),
    PCOL(rate_err),
    PCOL(fit_start),
    /* since sweep format 3 (issue 20: the cross-checks of Gamma_C) */
    PCOL(aging_slope),
    PCOL(aging_slope_err),
    PCOL(msd_alpha),
    PCOL(msd_alpha_err),
    PCOL(d2min_peak),
    PCOL(d2min_end),
    PCOL(d2min_ratio),
    PCOL(d2min_ratio_err),
};
#define SCOL(f)                                                                                    \
    {                                                                                              \
#f, offsetof(struct dem_sweep_state, f)                                                    \
    }
static const struct point_col state_cols[] = {
    SCOL(mu),
    SCOL(phi_0),
    SCOL(gamma_opt),
    SCOL(gamma_nc),
    SCOL(gamma_c),
    SCOL(gamma_ela),
    SCOL(gamma_c_lo),
    SCOL(gamma_c_hi),
    SCOL(gamma_c_no_rattlers),
    /* since sweep format 2 (issue 20); the CSV writes these after the columns above */
    SCOL(gamma_nc_phi0),
    SCOL(opt_delta),
    SCOL(opt_drift),
    SCOL(gamma_opt_p025),
    SCOL(gamma_opt_p16),
    SCOL(gamma_opt_p84),
    SCOL(gamma_opt_p975),
    SCOL(gamma_opt_defined),
    SCOL(gamma_nc_p025),
    SCOL(gamma_nc_p16),
    SCOL(gamma_nc_p84),
    SCOL(gamma_nc_p975),
    SCOL(gamma_nc_defined),
    /* since sweep format 3 (issue 20: Gamma_C's bootstrap and its cross-checks) */
    SCOL(gamma_c_p025),
    SCOL(gamma_c_p16),
    SCOL(gamma_c_p84),
    SCOL(gamma_c_p975),
    SCOL(gamma_c_defined),
    SCOL(gamma_c_aging),
    SCOL(gamma_c_aging_lo),
    SCOL(gamma_c_aging_hi),
    SCOL(gamma_c_aging_p025),
    SCOL(gamma_c_aging_p16),
    SCOL(gamma_c_aging_p84),
    SCOL(gamma_c_aging_p975),
    SCOL(gamma_c_aging_defined),
    SCOL(gamma_c_msd),
    SCOL(gamma_c_msd_lo),
    SCOL(gamma_c_msd_hi),
    SCOL(gamma_c_msd_p025),
    SCOL(gamma_c_msd_p16),
    SCOL(gamma_c_msd_p84),
    SCOL(gamma_c_msd_p975),
    SCOL(gamma_c_msd_defined),
    SCOL(gamma_c_d2min),
    SCOL(gamma_c_d2min_lo),
    SCOL(gamma_c_d2min_hi),
    SCOL(gamma_c_d2min_p025),
    SCOL(gamma_c_d2min_p16),
    SCOL(gamma_c_d2min_p84),
    SCOL(gamma_c_d2min_p975),
    SCOL(gamma_c_d2min_defined),
    SCOL(gamma_c_agree_lo),
    SCOL(gamma_c_agree_hi),
};
#define N_STATE_COLS_V1 9

/* The int32 columns: flags (int) and counts (size_t, cast: a sweep has far fewer than 2^31
 * jobs or points). _Generic takes the field's type from the struct, so that a column cannot
 * be read with the wrong width, and a field of another type does not compile. */
enum int_col_type { INT_COL_INT, INT_COL_SIZE };
struct int_col {
    const char *name;
    size_t offset;
    enum int_col_type type;
};
#define INT_COL_TYPE(x) _Generic((x), int : INT_COL_INT, size_t : INT_COL_SIZE)
#define INT_COL(T, f)                                                                              \
    {                                                                                              \
#f, offsetof(struct T, f), INT_COL_TYPE(((struct T *)0)->f)                                \
    }
#define PICOL(f) INT_COL(dem_sweep_point, f)
#define SICOL(f) INT_COL(dem_sweep_state, f)
static const struct int_col point_int_cols[] = {
    PICOL(n_jobs),
    PICOL(is_stationary),
    PICOL(is_transient_cut),
    PICOL(d2min_n_jobs),
};
static const struct int_col state_int_cols[] = {
    SICOL(is_opt_at_edge),    SICOL(is_opt_stationary), SICOL(is_boot),        SICOL(n_seeds_min),
    SICOL(gamma_c_n_defined), SICOL(gamma_c_agree),     SICOL(d2min_n_points),
};

static double field(const void *base, size_t offset)
{
    double v;
    memcpy(&v, (const char *)base + offset, sizeof v);
    return v;
}

static void write_table(struct dem_h5 *h, const char *group, const void *rows, size_t n,
                        size_t stride, const struct point_col *cols, size_t n_cols, double *buf)
{
    char name[128];
    dem_h5_group(h, group);
    for (size_t c = 0; c < n_cols; c++) {
        for (size_t k = 0; k < n; k++)
            buf[k] = field((const char *)rows + k * stride, cols[c].offset);
        snprintf(name, sizeof name, "%s/%s", group, cols[c].name);
        dem_h5_write(h, name, H5T_NATIVE_DOUBLE, n, 0, buf);
    }
}

static int32_t int_field(const void *base, const struct int_col *col)
{
    const char *at = (const char *)base + col->offset;
    if (col->type == INT_COL_SIZE) {
        size_t v;
        memcpy(&v, at, sizeof v);
        return (int32_t)v;
    }
    int v;
    memcpy(&v, at, sizeof v);
    return (int32_t)v;
}

/* after write_table: the group exists */
static void write_int_table(struct dem_h5 *h, const char *group, const void *rows, size_t n,
                            size_t stride, const struct int_col *cols, size_t n_cols, int32_t *buf)
{
    char name[128];
    for (size_t c = 0; c < n_cols; c++) {
        for (size_t k = 0; k < n; k++)
            buf[k] = int_field((const char *)rows + k * stride, &cols[c]);
        snprintf(name, sizeof name, "%s/%s", group, cols[c].name);
        dem_h5_write(h, name, H5T_NATIVE_INT32, n, 0, buf);
    }
}

int dem_sweep_write(const char *path, const struct dem_sweep_point *p, size_t n_points,
                    const struct dem_sweep_state *s, size_t n_states,
                    const struct dem_sweep_rules *r, const char *const *job_dirs, size_t n_jobs,
                    char *errmsg, size_t size)
{
    char tmp[PATH_MAX];
    if (dem_file_name(tmp, sizeof tmp, "%s.tmp", path)) {
        snprintf(errmsg, size, "path too long: '%.300s'", path);
        return DEM_EINVAL;
    }
    const size_t nmax = (n_points > n_states ? n_points : n_states) + 1;
    double *buf = malloc(nmax * sizeof *buf);
    int32_t *flag = malloc(nmax * sizeof *flag);
    if (!buf || !flag) {
        free(buf);
        free(flag);
        snprintf(errmsg, size, "out of memory");
        return DEM_ENOMEM;
    }
    struct dem_h5 h;
    int rc = dem_h5_create(&h, tmp, errmsg, size);
    if (!rc) {
        dem_h5_group(&h, "/demq");
        dem_h5_attr_string(&h, "/demq", "format", "demq-sweep");
        dem_h5_attr_u64(&h, "/demq", "format_version", 3);
        dem_h5_group(&h, "/rules");
        dem_h5_attr_double(&h, "/rules", "stationary_drift", r->stationary_drift);
        dem_h5_attr_double(&h, "/rules", "stationary_z", r->stationary_z);
        dem_h5_attr_double(&h, "/rules", "stationary_fraction", r->stationary_fraction);
        dem_h5_attr_double(&h, "/rules", "transient", r->transient);
        dem_h5_attr_u64(&h, "/rules", "transient_min_cycles", r->transient_min_cycles);
        dem_h5_attr_u64(&h, "/rules", "boot_replicates", r->boot_replicates);
        dem_h5_attr_u64(&h, "/rules", "boot_seed", r->boot_seed);
        dem_h5_attr_double(&h, "/rules", "xi_crossover", r->xi_crossover);
        dem_h5_attr_double(&h, "/rules", "caged_ratio", r->caged_ratio);
        dem_h5_attr_u64(&h, "/rules", "lag_short", r->lag_short);
        dem_h5_attr_u64(&h, "/rules", "lag_long", r->lag_long);
        dem_h5_attr_double(&h, "/rules", "aging_slope", r->aging_slope);
        dem_h5_attr_double(&h, "/rules", "msd_alpha", r->msd_alpha);
        dem_h5_attr_u64(&h, "/rules", "msd_lag_min", r->msd_lag_min);
        dem_h5_attr_u64(&h, "/rules", "msd_min_origins", r->msd_min_origins);
        dem_h5_attr_double(&h, "/rules", "d2min_ratio", r->d2min_ratio);
        dem_h5_group(&h, "/jobs");
        if (n_jobs)
            dem_h5_attr_strings(&h, "/jobs", "dirs", job_dirs, n_jobs);
        write_table(&h, "/points", p, n_points, sizeof *p, point_cols,
                    sizeof point_cols / sizeof point_cols[0], buf);
        write_int_table(&h, "/points", p, n_points, sizeof *p, point_int_cols,
                        sizeof point_int_cols / sizeof point_int_cols[0], flag);
        write_table(&h, "/state", s, n_states, sizeof *s, state_cols,
                    sizeof state_cols / sizeof state_cols[0], buf);
        write_int_table(&h, "/state", s, n_states, sizeof *s, state_int_cols,
                        sizeof state_int_cols / sizeof state_int_cols[0], flag);
        rc = dem_h5_close(&h);
    }
    free(buf);
    free(flag);
    if (!rc)
        rc = dem_file_commit_path(tmp, path, errmsg, size);
    if (rc)
        remove(tmp);
    return rc;
}

static void csv_num(FILE *fp, double v, int first)
{
    if (!first)
        fputc(',', fp);
    if (isfinite(v))
        fprintf(fp, "%.17g", v);
    else
        fputs("nan", fp);
}

int dem_sweep_write_csv(const char *path, const struct dem_sweep_point *p, size_t n_points,
                        const struct dem_sweep_state *s, size_t n_states, char *errmsg, size_t size)
{
    char tmp[PATH_MAX];
    if (dem_file_name(tmp, sizeof tmp, "%s.tmp", path)) {
        snprintf(errmsg, size, "path too long: '%.300s'", path);
        return DEM_EINVAL;
    }
    FILE *fp = fopen(tmp, "w");
    if (!fp) {
        snprintf(errmsg, size, "cannot create '%.400s'", tmp);
        return DEM_EIO;
    }
    /* one row per point; the state of its mu repeated on each row, so that one file holds
     * both (pandas: df.groupby("mu").first() for the state diagram) */
    for (size_t c = 0; c < sizeof point_cols / sizeof point_cols[0]; c++)
        fprintf(fp, "%s%s", c ? "," : "", point_cols[c].name);
    fputs(",n_jobs,is_stationary,is_transient_cut,gamma_opt,gamma_nc,gamma_c,gamma_ela,"
          "is_opt_at_edge,gamma_c_lo,gamma_c_hi,gamma_c_no_rattlers",
          fp);
    for (size_t c = N_STATE_COLS_V1; c < sizeof state_cols / sizeof state_cols[0]; c++)
        fprintf(fp, ",%s", state_cols[c].name);
    fputs(",is_opt_stationary,is_boot,n_seeds_min,d2min_n_jobs,gamma_c_n_defined,gamma_c_agree,"
          "d2min_n_points\n",
          fp);
    for (size_t k = 0; k < n_points; k++) {
        for (size_t c = 0; c < sizeof point_cols / sizeof point_cols[0]; c++)
            csv_num(fp, field(&p[k], point_cols[c].offset), c == 0);
        fprintf(fp, ",%zu,%d,%d", p[k].n_jobs, p[k].is_stationary, p[k].is_transient_cut);
        const struct dem_sweep_state *st = NULL;
        for (size_t q = 0; q < n_states; q++)
            if (s[q].mu == p[k].mu)
                st = &s[q];
        csv_num(fp, st ? st->gamma_opt : NAN, 0);
        csv_num(fp, st ? st->gamma_nc : NAN, 0);
        csv_num(fp, st ? st->gamma_c : NAN, 0);
        csv_num(fp, st ? st->gamma_ela : NAN, 0);
        fprintf(fp, ",%d", st ? st->is_opt_at_edge : 0);
        csv_num(fp, st ? st->gamma_c_lo : NAN, 0);
        csv_num(fp, st ? st->gamma_c_hi : NAN, 0);
        csv_num(fp, st ? st->gamma_c_no_rattlers : NAN, 0);
        for (size_t c = N_STATE_COLS_V1; c < sizeof state_cols / sizeof state_cols[0]; c++)
            csv_num(fp, st ? field(st, state_cols[c].offset) : NAN, 0);
        fprintf(fp, ",%d,%d,%zu,%zu,%d,%d,%zu\n", st ? st->is_opt_stationary : 0,
                st ? st->is_boot : 0, st ? st->n_seeds_min : 0, p[k].d2min_n_jobs,
                st ? st->gamma_c_n_defined : 0, st ? st->gamma_c_agree : -1,
                st ? st->d2min_n_points : 0);
    }
    if (ferror(fp)) {
        fclose(fp);
        remove(tmp);
        snprintf(errmsg, size, "cannot write '%.400s'", tmp);
        return DEM_EIO;
    }
    int rc = dem_file_commit(fp, tmp, path, errmsg, size);
    if (rc)
        remove(tmp);
    return rc;
}
