/* test_vanhove.c - VERIFICATION A8: the self Van Hove function G_s integrates to 1 and its
 * second moment equals the MSD, on synthetic displacements, for the histogram alone and through
 * the streaming analysis (a synthetic random-walk trajectory); also the exponential tail fit
 * on Laplace displacements (known xi) and the running-mean window rule. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"

static double gauss(struct dem_rng *g)
{
    double u = 1.0 - dem_rng_uniform(g), v = dem_rng_uniform(g);
    return sqrt(-2.0 * log(u)) * cos(2.0 * DEM_PI * v);
}

/* integral and second moment of the density (bin centres), and the binning bound of the
 * moment: |c^2 - d^2| <= (w/2)(2 d + w/2) for d in a bin of centre c */
static void moments(const struct dem_vanhove *g, double *m0, double *m2)
{
    double *dens = malloc(g->n_bins * sizeof *dens);
    dem_vanhove_density(g, dens);
    *m0 = *m2 = 0.0;
    for (size_t k = 0; k < g->n_bins; k++) {
        const double c = (k + 0.5) * g->width;
        *m0 += dens[k] * g->width;
        *m2 += c * c * dens[k] * g->width;
    }
    free(dens);
}

static void test_histogram(void)
{
    enum { N = 200000 };
    double *dx = malloc(N * sizeof *dx);
    struct dem_rng rng;
    dem_rng_seed(&rng, 8);
    double msd = 0.0, mean_abs = 0.0;
    for (size_t i = 0; i < N; i++) {
        dx[i] = 0.3 * gauss(&rng);
        msd += dx[i] * dx[i];
        mean_abs += fabs(dx[i]);
    }
    msd /= N;
    mean_abs /= N;
    struct dem_vanhove g;
    const double w = 0.01;
    CHECK_EQ_INT(dem_vanhove_init(&g, 400, w), 0); /* |dx| < 4, 13 sigma */
    CHECK_EQ_INT(dem_vanhove_add(&g, N, dx, 1.0, NULL), 0);
    double m0, m2;
    moments(&g, &m0, &m2);
    NOTE("A8 histogram, %d Gaussian dx (sigma 0.3), bins of %.2g: int G_s = %.15f, "
         "second moment %.6f, MSD <dx^2> %.6f (rel. diff %.2e)",
         N, w, m0, m2, msd, m2 / msd - 1.0);
    CHECK_EQ_INT((long long)g.n_over, 0);
    CHECK_NEAR(m0, 1.0, 1e-12);
    CHECK_NEAR(m2, msd, w * mean_abs + 0.25 * w * w); /* rigorous binning bound */
    CHECK_NEAR(m2, msd, 1e-3 * msd);                  /* and in fact much closer */
    /* scaled by sqrt(MSD): the normalised d_x of MODEL.md has second moment 1 */
    struct dem_vanhove gn;
    dem_vanhove_init(&gn, 1000, w);
    dem_vanhove_add(&gn, N, dx, sqrt(msd), NULL);
    moments(&gn, &m0, &m2);
    NOTE("A8 normalised d_x: int G_s = %.15f, second moment %.6f", m0, m2);
    CHECK_NEAR(m0, 1.0, 1e-12);
    CHECK_NEAR(m2, 1.0, 1e-3);
    /* what falls beyond the last bin is counted, and the density integrates to the rest */
    struct dem_vanhove gs;
    dem_vanhove_init(&gs, 100, w); /* d < 1: part of the values are beyond */
    dem_vanhove_add(&gs, N, dx, sqrt(msd), NULL);
    moments(&gs, &m0, &m2);
    CHECK(gs.n_over > 0);
    CHECK_NEAR(m0 + gs.n_over / gs.n_total, 1.0, 1e-12);
    /* a mask leaves disks out */
    uint8_t *mask = calloc(N, 1);
    for (size_t i = 0; i < N; i += 2)
        mask[i] = 1;
    struct dem_vanhove gm;
    dem_vanhove_init(&gm, 400, w);
    dem_vanhove_add(&gm, N, dx, 1.0, mask);
    CHECK_EQ_INT((long long)gm.n_total, N / 2);
    CHECK_EQ_INT(dem_vanhove_add(&gm, N, dx, 0.0, NULL), DEM_EINVAL);
    free(mask);
    dem_vanhove_release(&g);
    dem_vanhove_release(&gn);
    dem_vanhove_release(&gs);
    dem_vanhove_release(&gm);
    free(dx);
}

/* Laplace displacements (density exp(-|x|/b) / 2b, variance 2 b^2): the normalised
 * d_x = |x| / (b sqrt 2) has density sqrt(2) exp(-sqrt(2) d), so xi = 1/sqrt(2). */
static void test_tail_fit(void)
{
    enum { N = 1000000 };
    double *dx = malloc(N * sizeof *dx);
    struct dem_rng rng;
    dem_rng_seed(&rng, 9);
    const double b = 0.2;
    for (size_t i = 0; i < N; i++) {
        double u = 1.0 - dem_rng_uniform(&rng);
        dx[i] = (dem_rng_uniform(&rng) < 0.5 ? -b : b) * log(u);
    }
    struct dem_vanhove g;
    dem_vanhove_init(&g, 200, 0.1);
    dem_vanhove_add(&g, N, dx, b * sqrt(2.0), NULL);
    struct dem_vanhove_fit fit;
    CHECK_EQ_INT(dem_vanhove_tail_fit(&g, 1.0, 10.0, &fit), 0);
    NOTE("tail fit of Laplace d_x: xi = %.4f +- %.4f (exact %.4f), d_x in [%.1f, %.1f), %zu bins",
         fit.xi, fit.xi_err, 1.0 / sqrt(2.0), fit.d_lo, fit.d_hi, fit.n_bins_used);
    CHECK_NEAR(fit.xi, 1.0 / sqrt(2.0), 0.01);
    CHECK(fit.d_lo >= 0.95 && fit.d_hi > 5.0);
    /* a Gaussian tail decays much faster than the paper's crossover xi ~ 1.58 */
    for (size_t i = 0; i < N; i++)
        dx[i] = gauss(&rng);
    struct dem_vanhove gg;
    dem_vanhove_init(&gg, 200, 0.1);
    dem_vanhove_add(&gg, N, dx, 1.0, NULL);
    struct dem_vanhove_fit fg;
    CHECK_EQ_INT(dem_vanhove_tail_fit(&gg, 1.0, 10.0, &fg), 0);
    NOTE("tail fit of Gaussian d_x: xi = %.4f over [%.1f, %.1f)", fg.xi, fg.d_lo, fg.d_hi);
    CHECK(fg.xi < 0.6);
    /* too few counts: no fit */
    struct dem_vanhove ge;
    dem_vanhove_init(&ge, 200, 0.1);
    dem_vanhove_add(&ge, 5, dx, 1.0, NULL);
    CHECK_EQ_INT(dem_vanhove_tail_fit(&ge, 1.0, 10.0, &fg), DEM_EINVAL);
    CHECK(isnan(fg.xi));
    dem_vanhove_release(&g);
    dem_vanhove_release(&gg);
    dem_vanhove_release(&ge);
    free(dx);
}

/* The tail estimator's large-sample limit for a density known through its survival function
 * Sbar(d) = P(D >= d): the bins' expected shares from d_lo on, in the closed form of
 * dem_vanhove_tail_ml (the values beyond the last bin censored there). */
static double ml_limit(double (*sbar)(double), double d_lo, double w, size_t n_bins)
{
    const size_t k0 = (size_t)ceil(d_lo / w - 1e-9), K = n_bins - k0;
    double n_in = 0.0, s = 0.0;
    for (size_t j = 0; j < K; j++) {
        const double p = sbar((double)(k0 + j) * w) - sbar((double)(k0 + j + 1) * w);
        n_in += p;
        s += (double)j * p;
    }
    s += (double)K * sbar((double)n_bins * w);
    return -w / log(s / (n_in + s));
}

static double sbar_gauss(double d)
{
    return erfc(d / sqrt(2.0));
}

/* n values: a fraction f_heavy of Laplace(b_heavy), the rest Gaussian(sigma); is_heavy marks
 * the first kind. */
static void mixture(struct dem_rng *rng, size_t n, double f_heavy, double b_heavy, double sigma,
                    double *dx, uint8_t *is_heavy)
{
    for (size_t i = 0; i < n; i++) {
        const int heavy = dem_rng_uniform(rng) < f_heavy;
        if (heavy) {
            const double u = 1.0 - dem_rng_uniform(rng);
            dx[i] = (dem_rng_uniform(rng) < 0.5 ? -b_heavy : b_heavy) * log(u);
        } else {
            dx[i] = sigma * gauss(rng);
        }
        if (is_heavy)
            is_heavy[i] = (uint8_t)heavy;
    }
}

static double rms(size_t n, const double *dx, const uint8_t *is_included)
{
    double s = 0.0;
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        if (!is_included || is_included[i]) {
            s += dx[i] * dx[i];
            m++;
        }
    return sqrt(s / (double)m);
}

/* G_s of n values scaled by their own rms (the analysis' normalisation), into g (200 bins of
 * 0.1, as the analysis), and both estimators on it. */
static void estimate(struct dem_vanhove *g, size_t n, const double *dx, const uint8_t *mask,
                     double d_min, struct dem_vanhove_ml *ml, struct dem_vanhove_fit *fit,
                     double *scale)
{
    *scale = rms(n, dx, mask);
    dem_vanhove_init(g, 200, 0.1);
    dem_vanhove_add(g, n, dx, *scale, mask);
    CHECK_EQ_INT(dem_vanhove_tail_ml(g, d_min, ml), 0);
    dem_vanhove_tail_fit(g, 1.0, 10.0, fit);
}

/* The tail estimator on synthetic data with a known tail, each value scaled by the sample's
 * rms as the analysis does: Laplace (an exponential: xi = 1/sqrt 2 at every d_min), Gaussian
 * (the estimator's limit computed from erfc), a mixture of a narrow Gaussian core and a Laplace
 * tail (xi = b / rms: the tail of the heavy part), and the same mixture with its heavy disks
 * marked as rattlers: without them, the Gaussian value. Tolerance: 4 standard errors. The
 * least-squares fit of 0.1.0 (d_x >= 1, bins with >= 10 counts) is shown beside it: on the
 * mixture it reads the core, not the tail. */
static void test_tail_ml(void)
{
    enum { N = 1000000 };
    double *dx = malloc(N * sizeof *dx);
    uint8_t *heavy = malloc(N), *light = malloc(N);
    struct dem_rng rng;
    dem_rng_seed(&rng, 21);
    struct dem_vanhove g;
    struct dem_vanhove_ml ml;
    struct dem_vanhove_fit fit;
    double scale;

    /* Laplace, unit-variance after scaling: xi = 1/sqrt 2 at d_min 2 and 3 */
    mixture(&rng, N, 1.0, 0.3, 0.0, dx, NULL);
    for (int k = 0; k < 2; k++) {
        const double d_min = 2.0 + k;
        estimate(&g, N, dx, NULL, d_min, &ml, &fit, &scale);
        const double want = 0.3 / scale; /* the exponential's scale in units of the rms */
        NOTE("ML tail, Laplace, d_x >= %.1f: xi = %.4f +- %.4f (exact %.4f; %.0f values); "
             "LSQ fit %.4f",
             ml.d_lo, ml.xi, ml.xi_err, want, ml.n_tail, fit.xi);
        CHECK_NEAR(ml.xi, want, 4.0 * ml.xi_err);
        CHECK_NEAR(ml.xi_err, want / sqrt(ml.n_tail), 0.1 * want / sqrt(ml.n_tail));
        CHECK_NEAR(want, 1.0 / sqrt(2.0), 0.005);
        dem_vanhove_release(&g);
    }

    /* Gaussian: the mean excess above d_lo, far below the exponential's 0.707 */
    mixture(&rng, N, 0.0, 1.0, 0.7, dx, NULL);
    estimate(&g, N, dx, NULL, 2.0, &ml, &fit, &scale);
    const double want_g = ml_limit(sbar_gauss, 2.0, 0.1, 200);
    NOTE("ML tail, Gaussian, d_x >= 2: xi = %.4f +- %.4f (limit %.4f; %.0f values); LSQ fit %.4f",
         ml.xi, ml.xi_err, want_g, ml.n_tail, fit.xi);
    CHECK_NEAR(ml.xi, want_g, 4.0 * ml.xi_err);
    CHECK(want_g > 0.36 && want_g < 0.39);
    dem_vanhove_release(&g);

    /* mixture: 90% Gaussian of sigma 0.5, 10% Laplace of b 2 (the kurtosis of the paper's small
     * Gamma): the tail is the Laplace part's, xi = 2 / rms = 1.975 */
    mixture(&rng, N, 0.1, 2.0, 0.5, dx, heavy);
    estimate(&g, N, dx, NULL, 2.0, &ml, &fit, &scale);
    const double want_m = 2.0 / scale;
    NOTE("ML tail, mixture (0.9 Gaussian 0.5, 0.1 Laplace 2), d_x >= 2: xi = %.4f +- %.4f (exact "
         "%.4f; %.0f values); LSQ fit %.4f over [%.1f, %.1f)",
         ml.xi, ml.xi_err, want_m, ml.n_tail, fit.xi, fit.d_lo, fit.d_hi);
    CHECK_NEAR(ml.xi, want_m, 4.0 * ml.xi_err);
    CHECK(fit.xi < 0.8 * want_m); /* the fit of 0.1.0 misses the tail */
    dem_vanhove_release(&g);

    /* the same mixture, its heavy disks as rattlers: without them, the Gaussian value */
    size_t n_heavy = 0;
    for (size_t i = 0; i < N; i++) {
        light[i] = !heavy[i];
        n_heavy += heavy[i];
    }
    estimate(&g, N, dx, light, 2.0, &ml, &fit, &scale);
    NOTE("ML tail, the mixture without its rattlers (%.4f of the disks): xi = %.4f +- %.4f "
         "(Gaussian limit %.4f; scale %.4f, sigma 0.5)",
         (double)n_heavy / N, ml.xi, ml.xi_err, want_g, scale);
    CHECK_NEAR(ml.xi, want_g, 4.0 * ml.xi_err);
    dem_vanhove_release(&g);

    /* too few tail values: no estimate; an exact exponential in the bins: exact xi */
    struct dem_vanhove ge;
    dem_vanhove_init(&ge, 200, 0.1);
    dem_vanhove_add(&ge, 5, dx, 1.0, NULL);
    CHECK_EQ_INT(dem_vanhove_tail_ml(&ge, 2.0, &ml), DEM_EINVAL);
    CHECK(isnan(ml.xi));
    for (size_t k = 0; k < ge.n_bins; k++)
        ge.count[k] = 1e6 * exp(-(double)k * 0.1 / 0.9);
    ge.n_over = 1e6 * exp(-20.0 / 0.9) / (1.0 - exp(-0.1 / 0.9));
    ge.n_total = 1e9;
    CHECK_EQ_INT(dem_vanhove_tail_ml(&ge, 2.0, &ml), 0);
    CHECK_NEAR(ml.xi, 0.9, 1e-12);
    CHECK_NEAR(ml.d_lo, 2.0, 1e-12);
    dem_vanhove_release(&ge);
    free(dx);
    free(heavy);
    free(light);
}

/* A synthetic trajectory (n disks, random walks with Gaussian steps, a boundary ring that does
 * not move) through the streaming analysis: G_s of the cycles after the transient integrates to
 * 1 with second moment 1 (each cycle normalised by its own <dx^2>); Dx2(1) equals the mean of
 * dx^2 computed here; the lag-1 MSD equals <dx^2 + dy^2> of the same cycle; MSD(t) grows as
 * 2 sigma^2 t. */
static void test_stream(void)
{
    enum { NSIDE = 40, N = NSIDE * NSIDE, T = 120 };
    const double sigma = 0.05, a = 3.0;
    double *pos = malloc(2 * N * sizeof *pos), *x0 = malloc(2 * N * sizeof *x0);
    double *r = malloc(N * sizeof *r), *dx2 = calloc(T, sizeof *dx2), *dr2 = calloc(T, sizeof *dr2);
    uint8_t *bnd = malloc(N);
    for (size_t i = 0; i < N; i++) {
        pos[2 * i] = (double)(i % NSIDE) * a;
        pos[2 * i + 1] = (double)(i / NSIDE) * a;
        r[i] = i % 2 ? 1.4 : 1.0;
        bnd[i] =
            i % NSIDE == 0 || i % NSIDE == NSIDE - 1 || i / NSIDE == 0 || i / NSIDE == NSIDE - 1;
    }
    memcpy(x0, pos, 2 * N * sizeof *pos);
    struct dem_analysis_opts o;
    dem_analysis_defaults(&o);
    o.voronoi_every = 1000;
    o.msd_every = 10;
    struct dem_analysis an;
    const double gamma = 0.5; /* transient: t_w < 40 */
    int rc = dem_analysis_init(&an, &o, N, r, bnd, T, gamma, NSIDE * a, 0.5 * (NSIDE - 1) * a);
    CHECK_EQ_INT(rc, 0);
    if (rc)
        return;
    struct dem_rng rng;
    dem_rng_seed(&rng, 10);
    size_t n_mob = 0;
    for (size_t i = 0; i < N; i++)
        n_mob += !bnd[i];
    for (uint64_t t = 0; t < T; t++) {
        struct dem_frame f = {.cycle = t, .phi = 0.5 + 1e-3 * (double)t};
        if (t > 0) {
            double s = 0.0, s2 = 0.0;
            for (size_t i = 0; i < N; i++) {
                if (bnd[i])
                    continue;
                /* steps grow with t: each cycle has its own scale */
                const double sc = sigma * (1.0 + 0.01 * (double)t);
                const double ex = sc * gauss(&rng), ey = sc * gauss(&rng);
                pos[2 * i] += ex;
                pos[2 * i + 1] += ey;
                s += ex * ex;
                s2 += ex * ex + ey * ey;
            }
            dx2[t - 1] = s / (double)n_mob;
            dr2[t - 1] = s2 / (double)n_mob;
        }
        rc = dem_analysis_frame(&an, t, pos, &f);
        if (rc)
            break;
    }
    CHECK_EQ_INT(rc, 0);
    CHECK_EQ_INT(dem_analysis_finish(&an), 0);
    double m0, m2;
    moments(&an.gs, &m0, &m2);
    NOTE("A8 stream: %llu cycles in G_s (t_w %llu..%llu), int G_s = %.15f, second moment of "
         "normalised d_x %.5f (want 1)",
         (unsigned long long)an.gs_cycles, (unsigned long long)an.gs_first,
         (unsigned long long)an.gs_last, m0, m2);
    CHECK_EQ_INT(an.gs_cycles, T - 1 - 40);
    CHECK_EQ_INT(an.gs_first, 40);
    CHECK_NEAR(m0, 1.0, 1e-12);
    CHECK_NEAR(m2, 1.0, 0.1 * 0.1 / 4 + 0.1 * 0.8); /* bin 0.1: the rigorous bound ... */
    CHECK_NEAR(m2, 1.0, 2e-3);                      /* ... and what it really is */
    double worst = 0.0, worst_msd = 0.0;
    for (uint64_t t = 0; t + 1 < T; t++)
        worst = fmax(worst, fabs(an.dx2[t] - dx2[t]) / dx2[t]);
    for (size_t k = 0; k < an.n_origins; k++) {
        const double v = an.msd[k * an.n_lags + 0]; /* lag 1 */
        worst_msd = fmax(worst_msd, fabs(v - dr2[an.origin[k]]) / dr2[an.origin[k]]);
    }
    NOTE("A8 stream: Dx2(1) vs direct max rel. diff %.2e; lag-1 MSD vs <dx^2 + dy^2> %.2e", worst,
         worst_msd);
    CHECK(worst < 1e-12);
    CHECK(worst_msd < 1e-12);
    CHECK(isnan(an.dx2[T - 1]));
    CHECK_EQ_INT(an.lag[0], 1);
    /* MSD from t_w = 0 over the largest lag: sum of the per-cycle variances */
    const size_t l = an.n_lags - 1;
    const uint64_t lag = an.lag[l];
    double want = 0.0;
    for (uint64_t t = 1; t <= lag; t++) {
        const double sc = sigma * (1.0 + 0.01 * (double)t);
        want += 2.0 * sc * sc;
    }
    NOTE("MSD(0, %llu) = %.5f, expected %.5f", (unsigned long long)lag, an.msd[l], want);
    CHECK_NEAR(an.msd[l], want, 0.1 * want); /* 4 standard errors of a mean over 1444 disks */
    /* the fixed boundary is left out: the mobile disks are those counted */
    CHECK_EQ_INT(an.n_mobile, n_mob);
    dem_analysis_release(&an);
    free(pos);
    free(x0);
    free(r);
    free(bnd);
    free(dx2);
    free(dr2);
}

static void test_running_mean(void)
{
    enum { T = 200 };
    double in[T], out[T];
    for (size_t t = 0; t < T; t++)
        in[t] = (double)t;
    CHECK_EQ_INT(dem_stats_running_mean(T, in, 15, out), 0);
    CHECK(isnan(out[6]) && !isnan(out[7]) && !isnan(out[T - 8]) && isnan(out[T - 7]));
    CHECK_NEAR(out[7], 7.0, 1e-12);
    CHECK_NEAR(out[100], 100.0, 1e-12);
    CHECK_EQ_INT(dem_stats_running_mean(T, in, 50, out), 0);
    /* width 50: t - 25 .. t + 24, so a linear series gives t - 0.5 */
    CHECK(isnan(out[24]) && !isnan(out[25]) && !isnan(out[T - 25]) && isnan(out[T - 24]));
    CHECK_NEAR(out[100], 99.5, 1e-12);
    in[120] = NAN;
    dem_stats_running_mean(T, in, 15, out);
    CHECK(isnan(out[113]) && isnan(out[127]) && !isnan(out[112]) && !isnan(out[128]));
    CHECK_EQ_INT(dem_stats_running_mean(T, in, 0, out), DEM_EINVAL);
}

int main(void)
{
    test_histogram();
    test_tail_fit();
    test_tail_ml();
    test_stream();
    test_running_mean();
    return CHECK_SUMMARY();
}
