/* test_sweep.c - the sweep-level rules of docs/analysis.md on synthetic numbers with known
 * answers: phi_f and its drift, interpolated crossings, the state diagram (Gamma_opt,
 * Gamma_nc, Gamma_C, Gamma_ela) and the pooling of seeds. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"

static void test_phi_final(void)
{
    double phi[100], f, d;
    for (int t = 0; t < 100; t++)
        phi[t] = 0.8 + 1e-4 * t;
    CHECK_EQ_INT(dem_sweep_phi_final(100, phi, &f, &d), 0);
    CHECK_NEAR(f, 0.8 + 1e-4 * 94.5, 1e-14); /* mean of frames 90..99 */
    CHECK_NEAR(d, 1e-4 * 49, 1e-14);         /* slope times the 49 cycles of frames 50..99 */
    for (int t = 0; t < 100; t++)
        phi[t] = 0.85;
    dem_sweep_phi_final(100, phi, &f, &d);
    CHECK_NEAR(d, 0.0, 1e-15);
    /* 15 frames: the last ceil(1.5) = 2 */
    for (int t = 0; t < 15; t++)
        phi[t] = t;
    dem_sweep_phi_final(15, phi, &f, &d);
    CHECK_NEAR(f, 13.5, 1e-14);
    dem_sweep_phi_final(4, phi, &f, &d); /* 2 frames in the last half: no drift */
    CHECK(isnan(d));
    CHECK_NEAR(f, 3.0, 0);
}

static void test_state(void)
{
    const double g[5] = {0.01, 0.02, 0.05, 0.1, 0.2};
    const double pf[5] = {0.84, 0.85, 0.86, 0.845, 0.83};
    const double xi[5] = {3.0, 2.5, 2.0, 1.2, 0.6};
    const double ratio[5] = {1.1, 1.5, 3.0, 5.0, 10.0};
    struct dem_sweep_point p[5];
    for (int k = 0; k < 5; k++)
        p[k] = (struct dem_sweep_point){.mu = 0.1,
                                        .gamma = g[k],
                                        .phi_0 = 0.84,
                                        .phi_f = pf[k],
                                        .xi = xi[k],
                                        .msd_ratio = ratio[k]};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_state s;
    CHECK_EQ_INT(dem_sweep_state(5, p, &r, &s), 0);
    NOTE("state: Gamma_opt %g, Gamma_nc %.5f, Gamma_C %.5f, Gamma_ela %g", s.gamma_opt, s.gamma_nc,
         s.gamma_c, s.gamma_ela);
    CHECK_NEAR(s.gamma_opt, 0.05, 0);
    CHECK(!s.is_opt_at_edge);
    CHECK_NEAR(s.gamma_nc, 0.1 + 0.1 * 0.005 / 0.015, 1e-14);
    CHECK_NEAR(s.gamma_c, 0.05 + 0.05 * (2.0 - 1.58) / 0.8, 1e-14);
    CHECK(s.gamma_c_lo == s.gamma_c && s.gamma_c_hi == s.gamma_c); /* xi_err 0: no band */
    for (int k = 0; k < 5; k++)
        p[k].xi_err = 0.1;
    dem_sweep_state(5, p, &r, &s);
    NOTE("Gamma_C %.5f, one standard error of xi (0.1): [%.5f, %.5f]", s.gamma_c, s.gamma_c_lo,
         s.gamma_c_hi);
    CHECK_NEAR(s.gamma_c_lo, 0.05 + 0.05 * (1.9 - 1.58) / 0.8, 1e-14);
    CHECK_NEAR(s.gamma_c_hi, 0.05 + 0.05 * (2.1 - 1.58) / 0.8, 1e-14);
    CHECK(isnan(s.gamma_c_no_rattlers));
    CHECK_NEAR(s.gamma_ela, 0.02, 0);
    CHECK_NEAR(s.phi_0, 0.84, 1e-15);
    /* no caged amplitude, no return to phi_0, xi never above the crossover */
    for (int k = 0; k < 5; k++) {
        p[k].msd_ratio = 5.0;
        p[k].phi_f = 0.85 + 0.001 * k;
        p[k].xi = 1.0;
    }
    dem_sweep_state(5, p, &r, &s);
    CHECK(isnan(s.gamma_ela) && isnan(s.gamma_nc) && isnan(s.gamma_c));
    CHECK(s.is_opt_at_edge);
    CHECK_NEAR(s.gamma_opt, 0.2, 0);
    double x;
    const double y[4] = {1.0, NAN, 0.5, -0.5}, xx[4] = {0, 1, 2, 3};
    CHECK_EQ_INT(dem_sweep_crossing(4, xx, y, 0.0, 0, &x), 0);
    CHECK_NEAR(x, 2.5, 1e-15);
    CHECK_EQ_INT(dem_sweep_crossing(4, xx, y, 0.0, 3, &x), DEM_EINVAL);
}

/* two seeds: means, the stationary flag of both, G_s counts summed before the fit */
static void test_pool(void)
{
    struct dem_sweep_job j[2];
    memset(j, 0, sizeof j);
    static uint64_t lag[3] = {1, 10, 100};
    static double msd[2][3] = {{0.1, 0.2, 0.3}, {0.1, 0.4, 1.3}};
    double *cnt[2];
    for (int s = 0; s < 2; s++) {
        cnt[s] = calloc(100, sizeof **cnt);
        for (int b = 0; b < 100; b++)
            cnt[s][b] = floor(1e5 * exp(-(b + 0.5) * 0.1 / (s ? 1.2 : 0.8)));
        j[s] = (struct dem_sweep_job){.mu = 0.1,
                                      .gamma = 0.05,
                                      .seed = s + 1,
                                      .phi_0 = 0.83,
                                      .phi_f = 0.85 + 0.01 * s,
                                      .phi_drift = s ? 5e-4 : 2e-3,
                                      .gs_bins = 100,
                                      .gs_width = 0.1,
                                      .gs_count = cnt[s],
                                      .n_lags = 3,
                                      .lag = lag,
                                      .msd = msd[s]};
        for (int b = 0; b < 100; b++)
            j[s].gs_total += cnt[s][b];
    }
    const struct dem_sweep_job *jp[2] = {&j[0], &j[1]};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_point p;
    CHECK_EQ_INT(dem_sweep_pool(2, jp, &r, &p), 0);
    CHECK_EQ_INT(p.n_jobs, 2);
    CHECK_NEAR(p.phi_f, 0.855, 1e-15);
    CHECK(!p.is_stationary); /* seed 1 drifts by 2e-3 */
    CHECK_NEAR(p.msd_ratio, 0.8 / 0.3, 1e-14);
    struct dem_vanhove g;
    dem_vanhove_init(&g, 100, 0.1);
    for (int b = 0; b < 100; b++)
        g.count[b] = cnt[0][b] + cnt[1][b];
    g.n_total = j[0].gs_total + j[1].gs_total;
    struct dem_vanhove_fit fit;
    dem_vanhove_tail_fit(&g, 1.0, 10.0, &fit);
    struct dem_vanhove_ml ml;
    dem_vanhove_tail_ml(&g, DEM_ANALYSIS_ML_D_MIN, &ml);
    NOTE("pooled xi %.4f +- %.4f (seeds' own 0.8 and 1.2; least squares %.4f)", p.xi, p.xi_err,
         p.xi_lsq);
    CHECK_NEAR(p.xi, ml.xi, 0); /* the estimator of the summed counts */
    CHECK_NEAR(p.xi_err, ml.xi_err, 0);
    CHECK_NEAR(p.xi_lsq, fit.xi, 0);
    CHECK(p.xi > 0.8 && p.xi < 1.2);
    CHECK(isnan(p.xi_no_rattlers)); /* the jobs have no G_s without rattlers */
    /* with one: pooled likewise */
    j[0].gs_count_nr = cnt[1];
    j[1].gs_count_nr = cnt[1];
    j[0].gs_total_nr = j[1].gs_total_nr = j[1].gs_total;
    CHECK_EQ_INT(dem_sweep_pool(2, jp, &r, &p), 0);
    NOTE("pooled xi without rattlers %.4f (both 1.2)", p.xi_no_rattlers);
    CHECK_NEAR(p.xi_no_rattlers, 1.2, 0.05);
    j[0].gs_count_nr = j[1].gs_count_nr = NULL;
    j[1].gs_width = 0.2; /* seeds binned differently cannot be pooled */
    CHECK_EQ_INT(dem_sweep_pool(2, jp, &r, &p), DEM_EINVAL);
    dem_vanhove_release(&g);
    free(cnt[0]);
    free(cnt[1]);
}

int main(void)
{
    test_phi_final();
    test_state();
    test_pool();
    return CHECK_SUMMARY();
}
