/* test_sweep.c - the sweep-level rules of docs/analysis.md on synthetic numbers with known
 * answers: phi_f and its drift, interpolated crossings, the state diagram (Gamma_opt,
 * Gamma_nc, Gamma_C, Gamma_ela) and the pooling of seeds; since issue 20 the transient cut,
 * the compaction rate and its Gamma_nc, the stationarity rule and the seed bootstrap. */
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
    const double rate[5] = {3e-6, 2e-6, 1e-6, -1e-6, -2e-6};
    struct dem_sweep_point p[5];
    for (int k = 0; k < 5; k++)
        p[k] = (struct dem_sweep_point){.mu = 0.1,
                                        .gamma = g[k],
                                        .phi_0 = 0.84,
                                        .phi_f = pf[k],
                                        .xi = xi[k],
                                        .msd_ratio = ratio[k],
                                        .rate = rate[k]};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_state s;
    CHECK_EQ_INT(dem_sweep_state(5, p, &r, &s), 0);
    NOTE("state: Gamma_opt %g, Gamma_nc %.5f, Gamma_C %.5f, Gamma_ela %g", s.gamma_opt, s.gamma_nc,
         s.gamma_c, s.gamma_ela);
    CHECK_NEAR(s.gamma_opt, 0.05, 0);
    CHECK(!s.is_opt_at_edge);
    CHECK_NEAR(s.gamma_nc_phi0, 0.1 + 0.1 * 0.005 / 0.015, 1e-14);
    CHECK_NEAR(s.gamma_nc, 0.075,
               1e-15); /* the rate from Gamma_opt on: 1e-6 at 0.05, -1e-6 at 0.1 */
    CHECK(!s.is_boot && isnan(s.gamma_nc_p16)); /* only dem_sweep_bootstrap sets these */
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
        p[k].rate = 1e-6;
    }
    dem_sweep_state(5, p, &r, &s);
    CHECK(isnan(s.gamma_ela) && isnan(s.gamma_nc) && isnan(s.gamma_c) && isnan(s.gamma_nc_phi0));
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

/* the least-squares slope, its standard error, and where the transient ends */
static void test_slope_window(void)
{
    double y[200], b, e;
    for (int t = 0; t < 200; t++)
        y[t] = 0.8 + 2e-5 * t;
    CHECK_EQ_INT(dem_sweep_slope(200, y, 50, &b, &e), 0);
    CHECK_NEAR(b, 2e-5, 1e-17);
    CHECK_NEAR(e, 0.0, 1e-17); /* an exact line */
    /* +-a alternating about the line: slope unchanged to O(a / m), its error sqrt(12/m^3) a */
    for (int t = 0; t < 200; t++)
        y[t] = 0.8 + 2e-5 * t + (t % 2 ? 1e-4 : -1e-4);
    dem_sweep_slope(200, y, 0, &b, &e);
    NOTE("slope of a line +- 1e-4: %.4g +- %.3g (sqrt(12 / 200^3) 1e-4 = %.3g)", b, e,
         sqrt(12.0 / 8e6) * 1e-4);
    CHECK_NEAR(b, 2e-5, 2e-8);
    CHECK_REL(e, sqrt(12.0 / 8e6) * 1e-4, 0.01);
    CHECK_EQ_INT(dem_sweep_slope(200, y, 198, &b, &e), DEM_EINVAL);
    CHECK(isnan(b) && isnan(e));

    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    int cut;
    CHECK_EQ_INT(dem_sweep_window(1000, 0.1, &r, &cut), 200); /* t_w 0.1 >= 20 from t_w = 200 */
    CHECK_EQ_INT(cut, 1);
    CHECK_EQ_INT(dem_sweep_window(1000, 0.025, &r, &cut), 800); /* 200 cycles after it */
    CHECK_EQ_INT(cut, 1);
    /* 948: 52 cycles after it, fewer than T / 10 = 100: the last half */
    CHECK_EQ_INT(dem_sweep_window(1000, 0.0211, &r, &cut), 500);
    CHECK_EQ_INT(cut, 0);
    CHECK_EQ_INT(dem_sweep_window(1000, 0.01, &r, &cut), 500); /* 2000: after the run */
    CHECK_EQ_INT(cut, 0);
    CHECK_EQ_INT(dem_sweep_window(60, 0.5, &r, &cut), 40); /* 20 cycles left >= 10 */
    CHECK_EQ_INT(cut, 1);
    CHECK_EQ_INT(dem_sweep_window(60, 0.4, &r, &cut), 50); /* 50: 10 left, enough */
    CHECK_EQ_INT(cut, 1);
    CHECK_EQ_INT(dem_sweep_window(60, 0.39, &r, &cut), 30); /* 52: 8 left */
    CHECK_EQ_INT(cut, 0);
}

/* a G_s of 10 bins for jobs that need only to be poolable */
static double gs_flat[10] = {5, 4, 3, 2, 1, 1, 1, 1, 1, 1};
static void give_gs(struct dem_sweep_job *j)
{
    j->gs_bins = 10;
    j->gs_width = 0.1;
    j->gs_count = gs_flat;
    j->gs_total = 20;
}

/* A job at amplitude g whose phi is phi_lo through the transient (t_w g < 20), then
 * 0.84 + rate t_w: the fitted rate is exactly rate once the transient is cut. */
static void make_job(struct dem_sweep_job *j, size_t n, double g, double rate, double phi_lo,
                     const struct dem_sweep_rules *r)
{
    double *phi = malloc(n * sizeof *phi);
    for (size_t t = 0; t < n; t++)
        phi[t] = (double)t * g < 20.0 ? phi_lo : 0.84 + rate * (double)t;
    memset(j, 0, sizeof *j);
    j->mu = 0.1;
    j->gamma = g;
    dem_sweep_job_phi(n, phi, r, j);
    give_gs(j);
    free(phi);
}

/* Gamma_nc from the rate: linear rates a (0.17 - Gamma) cross zero at 0.17 exactly */
static void test_rate_nc(void)
{
    const double g[5] = {0.05, 0.1, 0.15, 0.2, 0.25}, a = 1e-5, nc = 0.17;
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job j[5];
    struct dem_sweep_point p[5];
    for (int k = 0; k < 5; k++) {
        make_job(&j[k], 1000, g[k], a * (nc - g[k]), 0.80, &r);
        const struct dem_sweep_job *jp = &j[k];
        CHECK_EQ_INT(dem_sweep_pool(1, &jp, &r, &p[k]), 0);
    }
    CHECK_EQ_INT(j[0].fit_start, 400);
    CHECK(j[0].is_transient_cut && p[0].is_transient_cut);
    CHECK_NEAR(j[1].rate, a * (nc - 0.1), 1e-18);
    CHECK_NEAR(j[1].rate_err, 0.0, 1e-18);
    CHECK_NEAR(p[1].rate, j[1].rate, 0);
    CHECK_NEAR(p[1].rate_err, j[1].rate_err, 0); /* one seed: the fit's error */
    CHECK(isnan(p[1].phi_f_err));
    CHECK_NEAR(p[1].fit_start, 200, 0);
    struct dem_sweep_state s;
    dem_sweep_state(5, p, &r, &s);
    NOTE("rates a (0.17 - Gamma) after the transient: Gamma_nc %.15g; phi_0-rule %g", s.gamma_nc,
         s.gamma_nc_phi0);
    CHECK_NEAR(s.gamma_nc, nc, 1e-12);
    CHECK(isnan(s.gamma_nc_phi0)); /* phi_f never returns to phi_0 = 0.80 */
    /* the transient not cut (t_w Gamma >= 0: every frame): the jump biases every rate up */
    r.transient = 0.0;
    for (int k = 0; k < 5; k++) {
        make_job(&j[k], 1000, g[k], a * (nc - g[k]), 0.80, &r);
        const struct dem_sweep_job *jp = &j[k];
        CHECK_EQ_INT(dem_sweep_pool(1, &jp, &r, &p[k]), 0);
    }
    dem_sweep_state(5, p, &r, &s);
    NOTE("the same with the transient in the fit: rate at 0.2 %.3g (true %.3g), Gamma_nc %g",
         p[3].rate, a * (nc - 0.2), s.gamma_nc);
    CHECK(p[3].rate > 0.0);
    CHECK(!(fabs(s.gamma_nc - nc) < 0.01));
}

/* the stationarity rule: a drift of 5e-4 over the last half fails (it passed the old 1e-3), a
 * flat series passes, a flat one too noisy to tell fails; Gamma_opt's own rule */
static void test_stationary(void)
{
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    double phi[1000];
    struct dem_rng rng;
    dem_rng_seed(&rng, 7);
    struct dem_sweep_job j;
    struct dem_sweep_point p;
    const struct dem_sweep_job *jp = &j;
    const double amp[3] = {0.0, 1e-5, 1e-3}, slope[3] = {1e-6, 0.0, 0.0};
    const int want[3] = {0, 1, 0};
    for (int c = 0; c < 3; c++) {
        for (int t = 0; t < 1000; t++)
            phi[t] = 0.85 + slope[c] * t + amp[c] * (2.0 * dem_rng_uniform(&rng) - 1.0);
        memset(&j, 0, sizeof j);
        j.gamma = 0.1;
        dem_sweep_job_phi(1000, phi, &r, &j);
        give_gs(&j);
        CHECK_EQ_INT(dem_sweep_pool(1, &jp, &r, &p), 0);
        NOTE("slope %g, noise +-%g: drift %.3g +- %.3g, stationary %d", slope[c], amp[c],
             j.phi_drift, j.phi_drift_err, p.is_stationary);
        CHECK_EQ_INT(p.is_stationary, want[c]);
    }
    CHECK_NEAR(j.phi_drift_err, 1e-3 / sqrt(3.0) * sqrt(12.0 / (500.0 * 500 * 500)) * 499, 3e-6);
    /* Gamma_opt at 0.02: decided by 0.852 - 0.851 = 1e-3; drifts below 2.5e-4 pass */
    const double pf[3] = {0.850, 0.852, 0.851};
    struct dem_sweep_point q[3];
    for (int k = 0; k < 3; k++)
        q[k] = (struct dem_sweep_point){
            .mu = 0.1, .gamma = 0.01 * (k + 1), .phi_f = pf[k], .phi_drift = 1e-4, .n_jobs = 1};
    struct dem_sweep_state s;
    dem_sweep_state(3, q, &r, &s);
    CHECK_NEAR(s.gamma_opt, 0.02, 0);
    CHECK_NEAR(s.opt_delta, 1e-3, 1e-15);
    CHECK_NEAR(s.opt_drift, 1e-4, 0);
    CHECK(s.is_opt_stationary);
    q[2].phi_drift = -3e-4; /* a neighbour still moving by more than 1/4 of the difference */
    dem_sweep_state(3, q, &r, &s);
    CHECK_NEAR(s.opt_drift, 3e-4, 0);
    CHECK(!s.is_opt_stationary);
    q[0].phi_drift = NAN; /* undefined: not decided */
    q[2].phi_drift = 0.0;
    dem_sweep_state(3, q, &r, &s);
    CHECK(!s.is_opt_stationary);
}

/* a run too short for t_w Gamma >= 20: the last half, flagged */
static void test_short_run(void)
{
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job j[2];
    make_job(&j[0], 100, 0.01, 1e-5, 0.84, &r); /* 2000 cycles of transient */
    make_job(&j[1], 3000, 0.01, 1e-5, 0.84, &r);
    CHECK_EQ_INT(j[0].is_transient_cut, 0);
    CHECK_EQ_INT(j[0].fit_start, 50);
    CHECK_EQ_INT(j[1].is_transient_cut, 1);
    CHECK_EQ_INT(j[1].fit_start, 2000);
    const struct dem_sweep_job *jp[2] = {&j[0], &j[1]};
    struct dem_sweep_point p;
    CHECK_EQ_INT(dem_sweep_pool(2, jp, &r, &p), 0);
    CHECK_EQ_INT(p.is_transient_cut, 0); /* one seed short: the point is */
    CHECK_NEAR(p.fit_start, 1025, 0);
}

/* The synthetic sweep of the bootstrap tests: n seeds at each of 5 amplitudes at mu = 0.1,
 * each job set by fill (amplitude index k, seed d; count: SYN_GS_BINS zeroed G_s bins of its
 * own, valid until the bootstrap is done), pooled per point; the state and its seed
 * bootstrap into s. */
#define SYN_GS_BINS 200
static void synthetic_sweep(size_t n_seeds, const struct dem_sweep_rules *r,
                            struct dem_sweep_state *s,
                            void (*fill)(struct dem_sweep_job *, size_t, size_t, double *))
{
    const double g[5] = {0.05, 0.1, 0.15, 0.2, 0.25};
    struct dem_sweep_job *j = calloc(5 * n_seeds, sizeof *j);
    const struct dem_sweep_job **jp = calloc(n_seeds, sizeof *jp);
    double *count = calloc(5 * n_seeds * SYN_GS_BINS, sizeof *count);
    struct dem_sweep_point p[5];
    for (size_t k = 0; k < 5; k++) {
        for (size_t d = 0; d < n_seeds; d++) {
            struct dem_sweep_job *x = &j[k * n_seeds + d];
            x->mu = 0.1;
            x->gamma = g[k];
            fill(x, k, d, &count[(k * n_seeds + d) * SYN_GS_BINS]);
            jp[d] = x;
        }
        CHECK_EQ_INT(dem_sweep_pool(n_seeds, jp, r, &p[k]), 0);
    }
    dem_sweep_state(5, p, r, s);
    CHECK_EQ_INT(dem_sweep_bootstrap(5, p, j, r, s), 0);
    free(count);
    free(jp);
    free(j);
}

/* rates a (0.17 - Gamma) +- sigma (alternating over the seeds, so the means are exact) and
 * phi_f peaked at Gamma = 0.1 +- sigma_phi */
static void fill_rate(struct dem_sweep_job *x, size_t k, size_t d, double *count)
{
    const double pf[5] = {0.850, 0.853, 0.851, 0.848, 0.846};
    const double sign = d % 2 ? 1.0 : -1.0;
    (void)count;
    x->seed = (double)d;
    x->phi_f = pf[k] + sign * 1.5e-3;
    x->rate = 1e-5 * (0.17 - x->gamma) + sign * 2e-7;
    x->rate_err = 1e-8;
    give_gs(x);
}

static void test_bootstrap(void)
{
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_state s1, s4, s16, again;
    synthetic_sweep(1, &r, &s1, fill_rate);
    CHECK_EQ_INT(s1.is_boot, 0); /* one seed: no interval, said so */
    CHECK_EQ_INT(s1.n_seeds_min, 1);
    CHECK(isnan(s1.gamma_opt_p16) && isnan(s1.gamma_nc_p975) && isnan(s1.gamma_nc_defined));
    synthetic_sweep(4, &r, &s4, fill_rate);
    synthetic_sweep(16, &r, &s16, fill_rate);
    synthetic_sweep(4, &r, &again, fill_rate);
    NOTE("Gamma_nc %.4f: 4 seeds [%.4f, %.4f] (68%%) [%.4f, %.4f] (95%%), 16 seeds [%.4f, %.4f] "
         "[%.4f, %.4f]",
         s4.gamma_nc, s4.gamma_nc_p16, s4.gamma_nc_p84, s4.gamma_nc_p025, s4.gamma_nc_p975,
         s16.gamma_nc_p16, s16.gamma_nc_p84, s16.gamma_nc_p025, s16.gamma_nc_p975);
    NOTE("Gamma_opt %.3f: 4 seeds [%.3f, %.3f] [%.3f, %.3f] (defined %.3f), 16 seeds [%.3f, %.3f] "
         "[%.3f, %.3f]",
         s4.gamma_opt, s4.gamma_opt_p16, s4.gamma_opt_p84, s4.gamma_opt_p025, s4.gamma_opt_p975,
         s4.gamma_opt_defined, s16.gamma_opt_p16, s16.gamma_opt_p84, s16.gamma_opt_p025,
         s16.gamma_opt_p975);
    CHECK(s4.is_boot && s16.is_boot);
    CHECK_NEAR(s4.gamma_nc, 0.17, 1e-12);
    CHECK_NEAR(s4.gamma_opt, 0.1, 0);
    for (int k = 0; k < 2; k++) {
        const struct dem_sweep_state *s = k ? &s16 : &s4;
        CHECK(s->gamma_nc_p025 <= s->gamma_nc_p16 && s->gamma_nc_p16 <= 0.17 &&
              0.17 <= s->gamma_nc_p84 && s->gamma_nc_p84 <= s->gamma_nc_p975);
        CHECK(s->gamma_opt_p025 <= 0.1 && 0.1 <= s->gamma_opt_p975);
        CHECK_NEAR(s->gamma_nc_defined, 1.0, 0);
        CHECK_NEAR(s->gamma_opt_defined, 1.0, 0);
    }
    /* 4 times the seeds: about half the width */
    const double w4 = s4.gamma_nc_p84 - s4.gamma_nc_p16, w16 = s16.gamma_nc_p84 - s16.gamma_nc_p16;
    NOTE("68%% width of Gamma_nc: %.4f with 4 seeds, %.4f with 16 (ratio %.2f)", w4, w16, w16 / w4);
    CHECK(w4 > 0.0 && w16 < 0.7 * w4 && w16 > 0.3 * w4);
    CHECK(s16.gamma_opt_p975 - s16.gamma_opt_p025 <= s4.gamma_opt_p975 - s4.gamma_opt_p025);
    /* deterministic: the same seed, the same numbers */
    CHECK(again.gamma_nc_p16 == s4.gamma_nc_p16 && again.gamma_opt_p975 == s4.gamma_opt_p975);
    r.boot_replicates = 0;
    synthetic_sweep(4, &r, &again, fill_rate);
    CHECK(!again.is_boot && isnan(again.gamma_nc_p16));
}

/* A job at amplitude g, T = n frames, whose Dx2(1) is 10 t_w^-1 through the transient
 * (t_w g < 20) and A t_w^slope after it; the last value NaN, as analysis.c leaves it. */
static void make_aging_job(struct dem_sweep_job *j, size_t n, double g, double slope,
                           const struct dem_sweep_rules *r)
{
    double *phi = malloc(n * sizeof *phi), *dx2 = malloc(n * sizeof *dx2);
    for (size_t t = 0; t < n; t++) {
        phi[t] = 0.85;
        dx2[t] = (double)t * g < 20.0 ? 10.0 / (double)(t + 1) : 0.2 * pow((double)t, slope);
    }
    dx2[n - 1] = NAN;
    memset(j, 0, sizeof *j);
    j->mu = 0.1;
    j->gamma = g;
    dem_sweep_job_phi(n, phi, r, j);
    dem_sweep_job_aging(n, dx2, j);
    give_gs(j);
    free(phi);
    free(dx2);
}

/* Gamma_C^aging: slopes s(Gamma) = -0.3 + 2 Gamma after the transient rise through -0.05 at
 * Gamma = 0.125 exactly; the transient's own decay (slope -1) must not enter the fit */
static void test_aging(void)
{
    const double g[5] = {0.05, 0.1, 0.15, 0.2, 0.25};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job j[5];
    struct dem_sweep_point p[5];
    for (int k = 0; k < 5; k++) {
        make_aging_job(&j[k], 2000, g[k], -0.3 + 2.0 * g[k], &r);
        const struct dem_sweep_job *jp = &j[k];
        CHECK_EQ_INT(dem_sweep_pool(1, &jp, &r, &p[k]), 0);
    }
    NOTE("aging slopes after the cut (t_w from %llu at 0.05): %.6f %.6f %.6f %.6f %.6f",
         (unsigned long long)j[0].fit_start, p[0].aging_slope, p[1].aging_slope, p[2].aging_slope,
         p[3].aging_slope, p[4].aging_slope);
    for (int k = 0; k < 5; k++) {
        CHECK_NEAR(p[k].aging_slope, -0.3 + 2.0 * g[k], 1e-12);
        CHECK_NEAR(p[k].aging_slope_err, 0.0, 1e-12); /* one seed: its fit's (exact: 0) */
    }
    struct dem_sweep_state s;
    CHECK_EQ_INT(dem_sweep_state(5, p, &r, &s), 0);
    NOTE("Gamma_C^aging %.15g (want 0.125)", s.gamma_c_aging);
    CHECK_NEAR(s.gamma_c_aging, 0.125, 1e-12);
    /* an error of 0.02 on every slope: s + 0.02 reaches -0.05 at 0.115, s - 0.02 at 0.135 */
    for (int k = 0; k < 5; k++)
        p[k].aging_slope_err = 0.02;
    dem_sweep_state(5, p, &r, &s);
    CHECK_NEAR(s.gamma_c_aging_lo, 0.115, 1e-12);
    CHECK_NEAR(s.gamma_c_aging_hi, 0.135, 1e-12);
    /* a threshold the slopes never reach: NaN, not the edge */
    r.aging_slope = 0.5;
    dem_sweep_state(5, p, &r, &s);
    CHECK(isnan(s.gamma_c_aging));
    /* two seeds with slopes -0.1 +- 0.02: mean -0.1, standard error of the mean 0.02 */
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job a[2];
    make_aging_job(&a[0], 2000, 0.1, -0.12, &r);
    make_aging_job(&a[1], 2000, 0.1, -0.08, &r);
    const struct dem_sweep_job *ap[2] = {&a[0], &a[1]};
    struct dem_sweep_point q;
    dem_sweep_pool(2, ap, &r, &q);
    CHECK_NEAR(q.aging_slope, -0.1, 1e-12);
    CHECK_NEAR(q.aging_slope_err, 0.02, 1e-12);
    /* too few cycles after the cut for a fit: NaN */
    double dx2[3] = {1.0, 1.0, NAN};
    struct dem_sweep_job z = {.fit_start = 1};
    CHECK_EQ_INT(dem_sweep_job_aging(3, dx2, &z), DEM_EINVAL);
    CHECK(isnan(z.aging_slope));
}

/* A job whose stationary MSD is ballistic (t^2) below lag 10 and c t^alpha from it, with a
 * last lag of only 2 origins holding a wrong value that the rule must leave out. */
static void make_msd_job(struct dem_sweep_job *j, double g, double alpha, uint64_t *lag,
                         double *msd, double *no)
{
    static const uint64_t lags[12] = {1, 2, 4, 6, 10, 16, 25, 40, 63, 100, 158, 251};
    for (int k = 0; k < 12; k++) {
        lag[k] = lags[k];
        msd[k] =
            lags[k] < 10 ? 1e-4 * (double)(lags[k] * lags[k]) : 0.01 * pow((double)lags[k], alpha);
        no[k] = 50.0;
    }
    msd[11] = 1e3;
    no[11] = 2.0;
    memset(j, 0, sizeof *j);
    j->mu = 0.1;
    j->gamma = g;
    j->n_lags = 12;
    j->lag = lag;
    j->msd = msd;
    j->msd_n = no;
    give_gs(j);
}

/* Gamma_C^MSD: exponents 0.45 + 2 Gamma rise through 0.9 at Gamma = 0.225 exactly */
static void test_msd_alpha(void)
{
    const double g[5] = {0.05, 0.1, 0.15, 0.2, 0.25};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job j[5];
    struct dem_sweep_point p[5];
    uint64_t lag[5][12];
    double msd[5][12], no[5][12];
    for (int k = 0; k < 5; k++) {
        make_msd_job(&j[k], g[k], 0.45 + 2.0 * g[k], lag[k], msd[k], no[k]);
        CHECK_EQ_INT(dem_sweep_job_msd_alpha(&r, &j[k]), 0);
        const struct dem_sweep_job *jp = &j[k];
        CHECK_EQ_INT(dem_sweep_pool(1, &jp, &r, &p[k]), 0);
    }
    NOTE("MSD exponents over lags 10 - 158: %.6f %.6f %.6f %.6f %.6f", p[0].msd_alpha,
         p[1].msd_alpha, p[2].msd_alpha, p[3].msd_alpha, p[4].msd_alpha);
    for (int k = 0; k < 5; k++)
        CHECK_NEAR(p[k].msd_alpha, 0.45 + 2.0 * g[k], 1e-12);
    struct dem_sweep_state s;
    dem_sweep_state(5, p, &r, &s);
    NOTE("Gamma_C^MSD %.15g (want 0.225)", s.gamma_c_msd);
    CHECK_NEAR(s.gamma_c_msd, 0.225, 1e-12);
    /* the lag floor matters: from lag 1 the ballistic start bends the fit */
    r.msd_lag_min = 1;
    dem_sweep_job_msd_alpha(&r, &j[0]);
    CHECK(fabs(j[0].msd_alpha - 0.55) > 0.05);
    /* a job without MSD lags: NaN */
    struct dem_sweep_job e = {0};
    CHECK_EQ_INT(dem_sweep_job_msd_alpha(&r, &e), DEM_EINVAL);
    CHECK(isnan(e.msd_alpha));
}

/* One hires loop 0 -> G -> -G -> 0 in steps of 0.002: D2min = a gamma^2 on the way out,
 * then growing to b at 0*. */
static size_t make_loop(double G, double a, double b, double *gamma, double *d2)
{
    const size_t q = (size_t)lround(G / 0.002);
    size_t n = 0;
    for (size_t k = 0; k <= 4 * q; k++) {
        double x = (double)k * 0.002;
        gamma[n] = k <= q ? x : k <= 3 * q ? 2.0 * G - x : x - 4.0 * G;
        d2[n] = k <= q ? a * gamma[n] * gamma[n]
                       : a * G * G + (b - a * G * G) * (double)(k - q) / (double)(3 * q);
        n++;
    }
    return n;
}

/* Gamma_C^D2min: ratios D2min(0*) / D2min(+Gamma) = 0.1 + 4 Gamma rise through 1 at 0.225; a
 * hires cycle in the transient is not used; no hires cycle: NaN and counted */
static void test_d2min(void)
{
    static double gamma[1000], d2[1000];
    double peak, end;
    const size_t nf = make_loop(0.1, 2.0, 0.5, gamma, d2);
    CHECK_EQ_INT(dem_sweep_hires_d2min(nf, gamma, d2, &peak, &end), 0);
    NOTE("loop of %zu frames: D2min(+Gamma) %.6g (want 0.02), D2min(0*) %.6g", nf, peak, end);
    CHECK_NEAR(peak, 2.0 * 0.01, 1e-15);
    CHECK_NEAR(end, 0.5, 1e-15);
    CHECK_EQ_INT(dem_sweep_hires_d2min(2, gamma, d2, &peak, &end), DEM_EINVAL);
    const double g[5] = {0.05, 0.1, 0.15, 0.2, 0.25};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_job j[5];
    struct dem_sweep_point p[5];
    for (int k = 0; k < 5; k++) {
        memset(&j[k], 0, sizeof j[k]);
        j[k].mu = 0.1;
        j[k].gamma = g[k];
        j[k].fit_start = 400;
        give_gs(&j[k]);
        /* cycles 100 (in the transient: ratio 50), 500 and 900 (ratios q -+ 0.05) */
        const double q = 0.1 + 4.0 * g[k], pk[3] = {1.0, 1.0, 2.0};
        const double en[3] = {50.0, q - 0.05, 2.0 * (q + 0.05)};
        const uint64_t cyc[3] = {100, 500, 900};
        CHECK_EQ_INT(dem_sweep_job_d2min(3, cyc, pk, en, &j[k]), 0);
        const struct dem_sweep_job *jp = &j[k];
        dem_sweep_pool(1, &jp, &r, &p[k]);
    }
    CHECK_EQ_INT(j[0].n_hires_used, 2);
    CHECK_NEAR(j[0].d2min_ratio, 0.3, 1e-14);
    CHECK_NEAR(j[0].d2min_ratio_err, 0.05, 1e-14); /* sd 0.0707 / sqrt 2 */
    CHECK_NEAR(j[0].d2min_peak, 1.5, 0);
    CHECK_EQ_INT(p[0].d2min_n_jobs, 1);
    CHECK_NEAR(p[0].d2min_ratio_err, 0.05, 1e-14); /* one seed: its cycles' error */
    struct dem_sweep_state s;
    dem_sweep_state(5, p, &r, &s);
    NOTE("Gamma_C^D2min %.15g (want 0.225), band [%.5f, %.5f]", s.gamma_c_d2min, s.gamma_c_d2min_lo,
         s.gamma_c_d2min_hi);
    CHECK_NEAR(s.gamma_c_d2min, 0.225, 1e-12);
    CHECK_NEAR(s.gamma_c_d2min_lo, 0.2125, 1e-12); /* 0.1 + 4 G + 0.05 = 1 */
    CHECK_NEAR(s.gamma_c_d2min_hi, 0.2375, 1e-12);
    CHECK_EQ_INT(s.d2min_n_points, 5);
    /* no hires cycle after the cut: NaN, flagged, never the transient's */
    for (int k = 0; k < 5; k++) {
        const uint64_t cyc[1] = {100};
        const double pk[1] = {1.0}, en[1] = {2.0};
        CHECK_EQ_INT(dem_sweep_job_d2min(1, cyc, pk, en, &j[k]), DEM_EINVAL);
        const struct dem_sweep_job *jp = &j[k];
        dem_sweep_pool(1, &jp, &r, &p[k]);
    }
    dem_sweep_state(5, p, &r, &s);
    CHECK(isnan(p[0].d2min_ratio) && p[0].d2min_n_jobs == 0);
    CHECK(isnan(s.gamma_c_d2min) && s.d2min_n_points == 0);
}

/* an exponential G_s tail of xi(Gamma) +- 0.3 (alternating over the seeds): the pooled xi
 * falls through 1.58 near Gamma = 0.125; the bootstrap of Gamma_C */
static void fill_xi(struct dem_sweep_job *x, size_t k, size_t d, double *count)
{
    const double xi[5] = {2.5, 1.9, 1.3, 0.9, 0.6};
    const double xs = xi[k] + (d % 2 ? 0.3 : -0.3);
    x->gs_bins = SYN_GS_BINS;
    x->gs_width = 0.1;
    x->gs_count = count;
    for (int b = 0; b < SYN_GS_BINS; b++) {
        count[b] = floor(2e3 * exp(-(b + 0.5) * 0.1 / xs));
        x->gs_total += count[b];
    }
}

static void test_gamma_c_boot(void)
{
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    r.boot_replicates = 500;
    struct dem_sweep_state s4, s16;
    synthetic_sweep(4, &r, &s4, fill_xi);
    synthetic_sweep(16, &r, &s16, fill_xi);
    NOTE("Gamma_C %.4f: 4 seeds [%.4f, %.4f] (68%%) [%.4f, %.4f] (95%%); 16 seeds [%.4f, %.4f]",
         s4.gamma_c, s4.gamma_c_p16, s4.gamma_c_p84, s4.gamma_c_p025, s4.gamma_c_p975,
         s16.gamma_c_p16, s16.gamma_c_p84);
    CHECK(s4.is_boot && s16.is_boot);
    CHECK(s4.gamma_c > 0.1 && s4.gamma_c < 0.15);
    CHECK_NEAR(s4.gamma_c_defined, 1.0, 0);
    for (int k = 0; k < 2; k++) {
        const struct dem_sweep_state *s = k ? &s16 : &s4;
        CHECK(s->gamma_c_p025 <= s->gamma_c_p16 && s->gamma_c_p16 <= s->gamma_c &&
              s->gamma_c <= s->gamma_c_p84 && s->gamma_c_p84 <= s->gamma_c_p975);
    }
    /* the seeds' scatter is in it (the Poisson error of 4 x 1e4 values alone is far smaller),
     * and it shrinks with more seeds */
    const double w4 = s4.gamma_c_p84 - s4.gamma_c_p16, w16 = s16.gamma_c_p84 - s16.gamma_c_p16;
    NOTE("68%% width of Gamma_C: %.4f with 4 seeds, %.4f with 16; one-s.e. band of xi %.4f", w4,
         w16, s4.gamma_c_hi - s4.gamma_c_lo);
    CHECK(w4 > 2.0 * (s4.gamma_c_hi - s4.gamma_c_lo));
    CHECK(w16 < 0.75 * w4 && w16 > 0.25 * w4);
}

/* the agreement rule on hand-made states */
static void test_agree(void)
{
    struct dem_sweep_point p = {.mu = 0.1, .gamma = 0.1};
    struct dem_sweep_rules r;
    dem_sweep_rules_defaults(&r);
    struct dem_sweep_state s;
    dem_sweep_state(1, &p, &r, &s); /* every estimate NaN */
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_n_defined, 0);
    CHECK_EQ_INT(s.gamma_c_agree, -1);
    /* without the bootstrap: the one-standard-error bands */
    s.gamma_c = 0.10, s.gamma_c_lo = 0.09, s.gamma_c_hi = 0.11;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_agree, -1); /* one estimate: nothing to compare */
    s.gamma_c_aging = 0.115, s.gamma_c_aging_lo = 0.105, s.gamma_c_aging_hi = 0.125;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_n_defined, 2);
    CHECK_EQ_INT(s.gamma_c_agree, 1);
    CHECK_NEAR(s.gamma_c_agree_lo, 0.105, 0);
    CHECK_NEAR(s.gamma_c_agree_hi, 0.11, 0);
    s.gamma_c_msd = 0.2, s.gamma_c_msd_lo = 0.18, s.gamma_c_msd_hi = 0.22;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_n_defined, 3);
    CHECK_EQ_INT(s.gamma_c_agree, 0); /* [0.18, 0.22] misses [0.09, 0.11] */
    CHECK(isnan(s.gamma_c_agree_lo));
    s.gamma_c_msd_lo = NAN; /* its lower end outside the grid: unbounded below */
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_agree, 1);
    CHECK_NEAR(s.gamma_c_agree_lo, 0.105, 0);
    /* a band that misses its own estimate is widened to hold it */
    s.gamma_c_msd = 0.108, s.gamma_c_msd_lo = 0.15, s.gamma_c_msd_hi = 0.2;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_agree, 1);
    /* with the bootstrap its 68% percentiles count, not the bands */
    s.is_boot = 1;
    s.gamma_c_p16 = 0.099, s.gamma_c_p84 = 0.101;
    s.gamma_c_aging_p16 = 0.112, s.gamma_c_aging_p84 = 0.118;
    s.gamma_c_msd_p16 = 0.10, s.gamma_c_msd_p84 = 0.11;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_agree, 0);
    s.gamma_c_p84 = 0.113;
    s.gamma_c_msd_p84 = 0.12;
    dem_sweep_agree(&s);
    CHECK_EQ_INT(s.gamma_c_agree, 1);
    CHECK_NEAR(s.gamma_c_agree_lo, 0.112, 0);
    CHECK_NEAR(s.gamma_c_agree_hi, 0.113, 0);
}

int main(void)
{
    test_phi_final();
    test_state();
    test_pool();
    test_slope_window();
    test_rate_nc();
    test_stationary();
    test_short_run();
    test_bootstrap();
    test_aging();
    test_msd_alpha();
    test_d2min();
    test_gamma_c_boot();
    test_agree();
    return CHECK_SUMMARY();
}
