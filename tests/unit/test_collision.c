/* test_collision.c - two-disk collisions against VERIFICATION.md rows C1-C6 and C14: the
 * normal restitution and contact duration of head-on collisions (paper's dt, fine dt, three
 * size pairs with one gamma, the elastic limit, five speeds), the attractive normal force at
 * the end of a contact, and the Coulomb cap at every step of oblique sliding collisions.
 * Tangential restitution is tested in test_oblique.c, rolling in test_rolling.c.
 *
 * Definitions. Disk 0 sits left of disk 1; n = del / r with del = x_0 - x_1 (min image), the
 * tangent t = (-n_y, n_x). Relative normal velocity vn = (v_0 - v_1) . n (negative while the
 * disks approach). Restitution e = -vn(after) / vn(before), "after" measured two steps after
 * the first step whose positions no longer overlap. Collision duration = (number of steps
 * whose positions overlap, overlap = R_0 + R_1 - r > 0) * dt. The normal force is F . n on
 * disk 0 (positive = repulsive); the tangential force is F . t, so |F_n| = |ccel r| and F_t
 * is the capped Cundall-Strack force of MODEL.md section 2 (no body force here).
 */
#include <string.h>

#include "check.h"
#include "dem.h"
#include "pair_geom.h"

#define PI 3.14159265358979323846

/* MODEL.md section 1, derived constants */
#define T_COL 4.032100218200207
#define GAMMA 0.3438144604795278
#define DT_PAPER 0.048385202618402484

#define MAX_STEPS 8192

/* The state of the pair after a step, in the contact frame. */

/* One collision, step by step. */
struct trace {
    int n_steps;
    double overlap[MAX_STEPS], fn[MAX_STEPS], ft[MAX_STEPS];
    struct geom before, after;
    int has_separated;
};

static struct trace tr;

/* Two disks of radii ri (left) and rj (right) with the centre of mass at rest, a relative
 * approach speed vn along x and a relative tangential speed vt along y, starting a fraction
 * phase of one step's approach apart, so that the contact forms inside the first step. */
static int pair_setup(struct dem_system *s, const struct dem_law *law, double ri, double rj,
                      double vn, double vt, double phase)
{
    int rc = dem_system_init(s, 2);
    if (rc)
        return rc;
    s->box = (struct dem_box){-50.0, -50.0, 100.0, 100.0};
    s->law = *law;
    const double gap = phase * vn * law->dt;
    const double mi = ri * ri, mj = rj * rj; /* pi cancels in the ratios */
    const double fi = mj / (mi + mj), fj = mi / (mi + mj);
    s->r[0] = ri;
    s->r[1] = rj;
    s->x[0] = -ri - 0.5 * gap;
    s->x[1] = rj + 0.5 * gap;
    s->vx[0] = fi * vn;
    s->vx[1] = -fj * vn;
    s->vy[0] = fi * vt;
    s->vy[1] = -fj * vt;
    return dem_system_setup(s, 0.1 * ri);
}

/* Runs the collision until the disks have separated (plus two steps), recording the overlap
 * and the forces of each step. Returns 0 once separated, -1 if MAX_STEPS did not suffice. */
static int collide(const struct dem_law *law, double ri, double rj, double vn, double vt,
                   double phase)
{
    struct dem_system s;
    memset(&tr, 0, sizeof tr);
    int rc = pair_setup(&s, law, ri, rj, vn, vt, phase);
    if (rc) {
        printf("setup failed: %s (%s)\n", dem_strerror(rc), s.errmsg);
        dem_system_release(&s);
        return -1;
    }
    geom_of(&s, &tr.before);
    int has_touched = 0, after_sep = -1;
    for (int k = 0; k < MAX_STEPS && after_sep < 2; k++) {
        if (step(&s))
            break;
        struct geom g;
        geom_of(&s, &g);
        tr.overlap[k] = g.overlap;
        tr.fn[k] = g.fn;
        tr.ft[k] = g.ft;
        tr.n_steps = k + 1;
        if (g.overlap > 0.0)
            has_touched = 1;
        else if (has_touched)
            after_sep++;
        tr.after = g;
    }
    tr.has_separated = after_sep >= 2;
    dem_system_release(&s);
    return tr.has_separated ? 0 : -1;
}

static int n_overlapping(void)
{
    int n = 0;
    for (int k = 0; k < tr.n_steps; k++)
        n += tr.overlap[k] > 0.0;
    return n;
}

static double restitution(void)
{
    return -tr.after.vn / tr.before.vn;
}

/* Head-on collision; returns the restitution, stores the duration. */
static double head_on(const struct dem_law *law, double ri, double rj, double vn, double phase,
                      double *t_contact)
{
    CHECK_EQ_INT(collide(law, ri, rj, vn, 0.0, phase), 0);
    if (t_contact)
        *t_contact = n_overlapping() * law->dt;
    return restitution();
}

/* The law's constants are the premise of every row below. */
static void test_law_constants(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    CHECK_REL(law.kn, 1.0, 1e-12);
    CHECK_REL(law.kt, 2.0 / 7.0, 1e-12);
    CHECK_REL(law.gamma_n, GAMMA, 1e-12);
    CHECK_REL(law.gamma_t, GAMMA, 1e-12);
    CHECK_REL(law.dt, DT_PAPER, 1e-12);
    CHECK_REL(law.mu, 0.3, 1e-12);
    CHECK_REL(dem_law_tcol(1.0, 0.5), T_COL, 1e-12);
}

/* C1: small-small, v_n0 = 1e-3, mu = 0. */
static void test_c1(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    double t_contact;
    const double e = head_on(&law, 1.0, 1.0, 1e-3, 0.5, &t_contact);
    NOTE("C1: e = %.6f (want 0.4985 +- 0.003), contact %.5f = %d steps (want %.5f +- 2 dt)", e,
         t_contact, n_overlapping(), T_COL);
    CHECK_NEAR(e, 0.4985, 0.003);
    CHECK_NEAR(t_contact, T_COL, 2.0 * law.dt);
    /* the disks leave along the line they came on, frictionless: no spin, no tangential */
    CHECK(fabs(tr.after.vt) <= 1e-15);
}

/* C2: C1 with dt = 0.001 t_col. */
static void test_c2(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    law.dt = 0.001 * T_COL;
    double t_contact;
    const double e = head_on(&law, 1.0, 1.0, 1e-3, 0.5, &t_contact);
    NOTE("C2: dt = 0.001 t_col: e = %.6f (want 0.49965 +- 0.001), contact %.5f", e, t_contact);
    CHECK_NEAR(e, 0.49965, 0.001);
    CHECK_NEAR(t_contact, T_COL, 2.0 * law.dt);
}

/* C3: the normal force of C1 turns attractive just before separation. For the damped
 * oscillator delta(t) = (v/w) exp(-gamma t/2) sin(w t), w = pi / t_col, the force
 * m_eff (w0^2 delta + gamma delta') vanishes at w t = pi - atan(gamma / A),
 * A = (w0^2 - gamma^2 / 2) / w, w0^2 = 2 k_n / m_S: it is attractive during the last
 * atan(gamma / A) / w = 0.5573 of the contact. */
static void test_c3(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    head_on(&law, 1.0, 1.0, 1e-3, 0.5, NULL);
    int last = -1, k_max = 0, first_neg = -1, n_neg = 0, n_sign_changes = 0;
    for (int k = 0; k < tr.n_steps; k++) {
        if (!(tr.overlap[k] > 0.0))
            continue;
        if (tr.overlap[k] > tr.overlap[k_max])
            k_max = k;
        if (tr.fn[k] < 0.0) {
            n_neg++;
            if (first_neg < 0)
                first_neg = k;
        }
        if (last >= 0 && (tr.fn[k] < 0.0) != (tr.fn[last] < 0.0))
            n_sign_changes++;
        last = k;
    }
    const double w = PI / T_COL, w0sq = 2.0 / PI;
    const double a = (w0sq - 0.5 * GAMMA * GAMMA) / w;
    const double t_att = atan(GAMMA / a) / w;
    NOTE("C3: F_n at the last overlapping step %.6g; attractive for %d steps = %.5f "
         "(want %.5f +- 2 dt), from step %d (overlap max at step %d)",
         last >= 0 ? tr.fn[last] : 0.0, n_neg, n_neg * law.dt, t_att, first_neg, k_max);
    CHECK(last >= 0);
    if (last < 0)
        return;
    CHECK(tr.fn[last] < 0.0);
    CHECK(first_neg > k_max);
    CHECK_EQ_INT(n_sign_changes, 1);
    CHECK_NEAR(n_neg * law.dt, t_att, 2.0 * law.dt);
}

/* C4: small-large and large-large pairs, the same single gamma. */
static void test_c4(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    double t_sl, t_ll;
    const double e_sl = head_on(&law, DEM_R_SMALL, DEM_R_LARGE, 1e-3, 0.5, &t_sl);
    const double e_ll = head_on(&law, DEM_R_LARGE, DEM_R_LARGE, 1e-3, 0.5, &t_ll);
    NOTE("C4: small-large e = %.6f (want 0.4475 +- 0.005, contact %.4f); large-large "
         "e = %.6f (want 0.3701 +- 0.005, contact %.4f)",
         e_sl, t_sl, e_ll, t_ll);
    CHECK_NEAR(e_sl, 0.4475, 0.005);
    CHECK_NEAR(e_ll, 0.3701, 0.005);
}

static double kinetic(double ri, double rj, const double v0[3], const double v1[3])
{
    const double mi = PI * ri * ri, mj = PI * rj * rj;
    return 0.5 * mi * (v0[0] * v0[0] + v0[1] * v0[1] + 0.5 * ri * ri * v0[2] * v0[2]) +
           0.5 * mj * (v1[0] * v1[0] + v1[1] * v1[1] + 0.5 * rj * rj * v1[2] * v1[2]);
}

/* C5: elastic frictionless (gamma = 0, mu = 0): e = 1, kinetic energy restored. */
static void test_c5(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    law.gamma_n = 0.0;
    law.gamma_t = 0.0;
    struct dem_system s;
    int rc = pair_setup(&s, &law, 1.0, 1.0, 1e-3, 0.0, 0.5);
    CHECK_EQ_INT(rc, 0);
    if (rc) {
        dem_system_release(&s);
        return;
    }
    const double a0[3] = {s.vx[0], s.vy[0], s.w[0]}, a1[3] = {s.vx[1], s.vy[1], s.w[1]};
    const double ke0 = kinetic(1.0, 1.0, a0, a1);
    struct geom g0, g;
    geom_of(&s, &g0);
    g = g0;
    int has_touched = 0, after_sep = -1;
    for (int k = 0; k < MAX_STEPS && after_sep < 2; k++) {
        if (step(&s))
            break;
        geom_of(&s, &g);
        if (g.overlap > 0.0)
            has_touched = 1;
        else if (has_touched)
            after_sep++;
    }
    const double b0[3] = {s.vx[0], s.vy[0], s.w[0]}, b1[3] = {s.vx[1], s.vy[1], s.w[1]};
    const double ke1 = kinetic(1.0, 1.0, b0, b1);
    const double e = -g.vn / g0.vn;
    NOTE("C5: gamma = 0: e = %.8f (want 1 +- 2e-4), KE after / before = %.8f", e, ke1 / ke0);
    CHECK_EQ_INT(after_sep, 2);
    CHECK_NEAR(e, 1.0, 2e-4);
    CHECK_NEAR(ke1 / ke0, 1.0, 4e-4); /* KE goes as e^2 */
    dem_system_release(&s);
}

/* C6: C1 at v_n0 = 1e-6 ... 1e-2: one restitution to 0.2%. The contact forms at a different
 * point of a step for each speed, so the spread also covers the onset phase. */
static void test_c6(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.0);
    double e_min = INFINITY, e_max = -INFINITY;
    for (int p = -6; p <= -2; p++) {
        const double vn = pow(10.0, p);
        const double e = head_on(&law, 1.0, 1.0, vn, 0.1 + 0.2 * (p + 6), NULL);
        NOTE("C6: v_n0 = 1e%d: e = %.8f", p, e);
        CHECK_NEAR(e, 0.4985, 0.003);
        e_min = fmin(e_min, e);
        e_max = fmax(e_max, e);
    }
    NOTE("C6: spread (max - min) / min = %.3g (want <= 2e-3)", (e_max - e_min) / e_min);
    CHECK(e_max - e_min <= 2e-3 * e_min);
}

/* C14: an oblique collision that slides; |F_t| <= mu |F_n| at every step, to 1e-12. The
 * tangential speed is chosen so that the contact slides throughout (large vt) or slides and
 * then sticks (vt comparable to mu v_n): the check must see capped steps in both. */
static void c14_run(double ri, double rj, double mu, double vt_over_vn)
{
    struct dem_law law;
    dem_law_paper(&law, mu);
    const double vn = 1e-3;
    CHECK_EQ_INT(collide(&law, ri, rj, vn, vt_over_vn * vn, 0.5), 0);
    int n_touch = 0, n_capped = 0, n_over = 0;
    double worst = 0.0;
    for (int k = 0; k < tr.n_steps; k++) {
        if (!(tr.overlap[k] > 0.0))
            continue;
        n_touch++;
        const double cap = mu * fabs(tr.fn[k]), ft = fabs(tr.ft[k]);
        if (ft > cap * (1.0 + 1e-12))
            n_over++;
        if (ft >= cap * (1.0 - 1e-9))
            n_capped++;
        if (cap > 0.0)
            worst = fmax(worst, ft / cap - 1.0);
    }
    NOTE("C14: R %.1f/%.1f mu %.2f vt/vn %.2f: %d contact steps, %d at the cap, "
         "max |F_t| / (mu |F_n|) - 1 = %.3g (want <= 1e-12)",
         ri, rj, mu, vt_over_vn, n_touch, n_capped, worst);
    CHECK_EQ_INT(n_over, 0);
    CHECK(n_capped >= 10);
}

static void test_c14(void)
{
    c14_run(1.0, 1.0, 0.3, 10.0); /* slides throughout */
    c14_run(1.0, 1.0, 0.3, 1.5);  /* slides, then sticks */
    c14_run(DEM_R_SMALL, DEM_R_LARGE, 0.1, 2.0);
    c14_run(DEM_R_LARGE, DEM_R_LARGE, 1.0, 3.0);
}

int main(void)
{
    test_law_constants();
    test_c1();
    test_c2();
    test_c3();
    test_c4();
    test_c5();
    test_c6();
    test_c14();
    return CHECK_SUMMARY();
}
