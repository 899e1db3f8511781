/* test_oblique.c - oblique collisions of two small disks with frozen geometry against
 * VERIFICATION.md rows C7 (tangential restitution beta_t at five normalised incidences Psi),
 * C8 (the tangential impulse of gross sliding) and C9 (beta_t does not depend on mu at fixed
 * Psi). Head-on restitution is tested in test_collision.c.
 *
 * Definitions. Disk 0 sits left of disk 1; n = del / r, del = x_0 - x_1, t = (-n_y, n_x).
 * v_n0 = 1e-7 is the relative approach speed, so small that the normal barely turns during the
 * contact ("geometry frozen"). The slip velocity at the contact point is MODEL.md section 2's
 * vtr = vt + wr (dely, -delx), wr = (R_0 w_0 + R_1 w_1) / r, projected on t: v_c = vtr . t;
 * with zero spins at incidence v_c0 is the relative tangential centre velocity. The normalised
 * incidence is Psi = |v_c0| / (mu (1 + e_n) v_n0) with e_n the normal restitution the model
 * gives at this dt (measured here by a head-on collision). beta_t = -v_c' / v_c0 with v_c'
 * measured two steps after the disks stop overlapping (positive beta_t: the slip reversed).
 *
 * Where within a time step the contact forms (its phase) matters at Psi = 0.05: the tangential
 * force is tiny, and only if a step happens to land where F_n crosses zero does the cap release
 * the spring early (beta_t = +0.179 instead of +0.167 at phase 1/2; the dt -> 0 limit, where
 * the cap always catches the zero, is +0.187). C7 therefore collides at eight phases
 * 0, 1/8, ..., 7/8 and checks the median against the table (and prints the spread); C8 and C9
 * use phase 1/4.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"
#include "pair_geom.h"

#define PI 3.14159265358979323846
#define V_N0 1e-7
#define MAX_STEPS 4096

struct collision {
    struct geom before, after;
    double vc_min, vc_max; /* over the steps in contact */
    double impulse_n_abs;  /* sum over contact steps of |F_n| dt */
    int n_contact;
    int has_separated;
};

/* Two small disks, centre of mass at rest, relative velocity (v_n0, vt) in (x, y), starting
 * phase steps of approach apart; runs until two steps after they separate. */
static int collide(double mu, double vt, double phase, struct collision *c)
{
    struct dem_system s;
    memset(c, 0, sizeof *c);
    int rc = dem_system_init(&s, 2);
    if (rc)
        return rc;
    s.box = (struct dem_box){-50.0, -50.0, 100.0, 100.0};
    dem_law_paper(&s.law, mu);
    const double gap = phase * V_N0 * s.law.dt;
    s.r[0] = s.r[1] = DEM_R_SMALL;
    s.x[0] = -DEM_R_SMALL - 0.5 * gap;
    s.x[1] = DEM_R_SMALL + 0.5 * gap;
    s.vx[0] = 0.5 * V_N0;
    s.vx[1] = -0.5 * V_N0;
    s.vy[0] = 0.5 * vt;
    s.vy[1] = -0.5 * vt;
    rc = dem_system_setup(&s, 0.1);
    if (rc) {
        printf("setup failed: %s (%s)\n", dem_strerror(rc), s.errmsg);
        dem_system_release(&s);
        return rc;
    }
    geom_of(&s, &c->before);
    c->vc_min = INFINITY;
    c->vc_max = -INFINITY;
    int after_sep = -1;
    for (int k = 0; k < MAX_STEPS && after_sep < 2; k++) {
        if (step(&s))
            break;
        struct geom g;
        geom_of(&s, &g);
        if (g.overlap > 0.0) {
            c->n_contact++;
            c->vc_min = fmin(c->vc_min, g.vc);
            c->vc_max = fmax(c->vc_max, g.vc);
            c->impulse_n_abs += fabs(g.fn) * s.law.dt;
        } else if (c->n_contact) {
            after_sep++;
        }
        c->after = g;
    }
    c->has_separated = after_sep >= 2;
    dem_system_release(&s);
    return c->has_separated ? 0 : -1;
}

/* The normal restitution at v_n0 with this dt (frictionless head-on). */
static double measure_en(void)
{
    struct collision c;
    CHECK_EQ_INT(collide(0.0, 0.0, 0.25, &c), 0);
    return -c.after.vn / c.before.vn;
}

/* beta_t of the collision at normalised incidence psi and contact phase; fills c. */
static double beta_t_at(double mu, double psi, double en, double phase, struct collision *c)
{
    const double vt = psi * mu * (1.0 + en) * V_N0;
    CHECK_EQ_INT(collide(mu, vt, phase, c), 0);
    return -c->after.vc / c->before.vc;
}

static double beta_t(double mu, double psi, double en, struct collision *c)
{
    return beta_t_at(mu, psi, en, 0.25, c);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static const double psis[] = {0.05, 1.0, 3.0, 10.0, 20.0};
static const double betas[] = {0.167, 0.095, -0.089, -0.680, -0.840};
#define N_PSI (sizeof psis / sizeof psis[0])

/* C7: mu = 0.3, beta_t at the listed Psi, +- 0.01: the median over eight contact phases. */
static void test_c7(double en)
{
    for (size_t k = 0; k < N_PSI; k++) {
        double b[8];
        struct collision c;
        for (int p = 0; p < 8; p++) {
            b[p] = beta_t_at(0.3, psis[k], en, p / 8.0, &c);
            /* frozen geometry: the normal is the incoming one to well below the tolerances */
            CHECK(fabs(c.after.ny - c.before.ny) < 1e-4);
        }
        qsort(b, 8, sizeof b[0], cmp_double);
        const double median = 0.5 * (b[3] + b[4]);
        NOTE("C7: Psi = %5.2f: beta_t median over 8 phases %+.5f (want %+.3f +- 0.01), "
             "range %+.5f .. %+.5f",
             psis[k], median, betas[k], b[0], b[7]);
        CHECK_NEAR(median, betas[k], 0.01);
    }
}

/* C8: under gross sliding (Psi >= 10) the slip never stops and the relative tangential
 * centre velocity changes by mu times the normal impulse per m_eff.
 *
 * VERIFICATION.md writes that impulse as (1 + e) v_n0, the net normal impulse. But the Coulomb
 * cap of MODEL.md section 2 is mu |ccel r| and the normal force turns attractive at the end of
 * the contact (row C3), so the friction impulse is mu times the integral of |F_n|, larger than
 * the net one by a factor K. C7's own -0.680 at Psi = 10 is -1 + 3 K / Psi with this K (for
 * disks the slip changes three times as fast as the centre velocity), not with K = 1 (-0.70).
 * K comes from the damped oscillator of C3, per unit v_n0 and m_eff:
 * F_n(t) = e^{-gamma t / 2} (A sin wt + gamma cos wt), attractive on [pi - atan(gamma / A),
 * pi] / w; K = 1 + 2 |attractive integral| / (1 + e). */
static double attractive_factor(void)
{
    const double tcol = 4.032100218200207, gamma = 0.3438144604795278;
    const double w = PI / tcol, w0sq = 2.0 / PI, e = exp(-0.5 * gamma * tcol);
    const double a = (w0sq - 0.5 * gamma * gamma) / w, g = -0.5 * gamma;
    /* antiderivative e^{g t} (cs sin wt + cc cos wt) of e^{g t} (a sin wt + gamma cos wt) */
    const double d = g * g + w * w;
    const double cs = (g * a + w * gamma) / d, cc = (g * gamma - w * a) / d;
    const double t1 = (PI - atan(gamma / a)) / w;
    const double f1 = exp(g * t1) * (cs * sin(w * t1) + cc * cos(w * t1));
    const double f2 = e * (cs * sin(PI) + cc * cos(PI));
    return 1.0 + 2.0 * fabs(f2 - f1) / (1.0 + e);
}

static void test_c8(double en)
{
    const double mu = 0.3, k_att = attractive_factor();
    NOTE("C8: normal impulse factor K = int |F_n| / int F_n = %.6f (analytic)", k_att);
    for (size_t k = 0; k < N_PSI; k++) {
        if (psis[k] < 10.0)
            continue;
        struct collision c;
        beta_t(mu, psis[k], en, &c);
        const double sign = c.before.vc > 0.0 ? 1.0 : -1.0;
        const double dvt = sign * (c.before.vt - c.after.vt);
        const double want_net = mu * (1.0 + en) * V_N0;
        NOTE("C8: Psi = %5.2f: change of tangential centre velocity / (mu (1 + e) v_n0) = "
             "%.6f (want K = %.6f, 1%%); mu int |F_n| dt / m_eff over it = %.6f",
             psis[k], dvt / want_net, k_att, mu * c.impulse_n_abs / (0.5 * PI) / want_net);
        /* gross sliding: the slip keeps its sign through the contact */
        CHECK(c.before.vc > 0.0 ? c.vc_min > 0.0 : c.vc_max < 0.0);
        CHECK_REL(dvt, want_net * k_att, 0.01);
    }
}

/* C9: at fixed Psi, beta_t at mu = 0.01, 0.1, 1 equals that at mu = 0.3 to 1e-4. */
static void test_c9(double en)
{
    const double mus[] = {0.01, 0.1, 1.0};
    for (size_t k = 0; k < N_PSI; k++) {
        struct collision c;
        const double b_ref = beta_t(0.3, psis[k], en, &c);
        double worst = 0.0;
        for (size_t m = 0; m < sizeof mus / sizeof mus[0]; m++) {
            const double b = beta_t(mus[m], psis[k], en, &c);
            CHECK_NEAR(b, b_ref, 1e-4);
            worst = fmax(worst, fabs(b - b_ref));
        }
        NOTE("C9: Psi = %5.2f: max |beta_t(mu) - beta_t(0.3)| over mu = 0.01, 0.1, 1: %.3g "
             "(want <= 1e-4)",
             psis[k], worst);
    }
}

int main(void)
{
    const double en = measure_en();
    NOTE("normal restitution at v_n0 = %g: e_n = %.6f", V_N0, en);
    CHECK_NEAR(en, 0.4985, 0.003);
    test_c7(en);
    test_c8(en);
    test_c9(en);
    return CHECK_SUMMARY();
}
