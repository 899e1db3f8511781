/* test_shear.c - the mechanics of the shear protocol (shear.c), independent of the job runner:
 * - the strain path is exact: gamma = 0 at the start, middle and end of a cycle, +-Gamma at the
 *   turning points, steps of dgamma in between;
 * - a dilute cell (no contacts) shows no non-affine motion over a cycle: every mobile disk is
 *   bit for bit where it was, while the boundary layers were sheared and the barostat (no
 *   pressure) shrank the cell;
 * - in a dense cell the boundary disks return exactly to their reference positions relative
 *   to H at gamma = 0, move with the affine velocity and do not spin;
 * - the pressure of the mobile disks of the fresh cell is the packing's pressure (the area of
 *   the rigid layers is not counted as stress-free area);
 * - coordination with fixed disks; a cell too small for its layers is refused.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"

/* side x side disks on a square lattice of spacing a, radii alternating 1 and 1.4 */
static void lattice(struct dem_system *s, int side, double a, double mu)
{
    CHECK_EQ_INT(dem_system_init(s, (size_t)(side * side)), DEM_OK);
    dem_law_paper(&s->law, mu);
    s->box = (struct dem_box){0.0, 0.0, side * a, side * a};
    for (int i = 0; i < side * side; i++) {
        s->x[i] = (i % side + 0.5) * a;
        s->y[i] = (i / side + 0.5) * a;
        s->r[i] = (i + i / side) % 2 ? 1.4 : 1.0;
    }
}

static void test_strain_path(void)
{
    struct dem_system s;
    lattice(&s, 16, 3.3, 0.1);
    struct dem_shear sh;
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    p.gamma_amp = 0.05;
    p.inertial = 1e-2;
    CHECK_EQ_INT(dem_shear_prepare(&sh, &s, &p), DEM_OK);
    const uint64_t q = sh.n_quarter;
    NOTE("Gamma 0.05, I 1e-2: n_quarter %llu, dgamma %.6g (rate off by %.2e relative)",
         (unsigned long long)q, sh.dgamma, sh.dgamma / s.law.dt / (1e-2 * sqrt(4e-3)) - 1.0);
    CHECK(dem_shear_gamma_at(&sh, 0) == 0.0);
    CHECK(dem_shear_gamma_at(&sh, 2 * q) == 0.0);
    CHECK(dem_shear_gamma_at(&sh, 4 * q) == 0.0);
    CHECK_NEAR(dem_shear_gamma_at(&sh, q), 0.05, 1e-15);
    CHECK_NEAR(dem_shear_gamma_at(&sh, 3 * q), -0.05, 1e-15);
    int monotone = 1;
    for (uint64_t k = 1; k <= 4 * q; k++) {
        const double d = dem_shear_gamma_at(&sh, k) - dem_shear_gamma_at(&sh, k - 1);
        const double want = (k <= q || k > 3 * q) ? sh.dgamma : -sh.dgamma;
        monotone &= fabs(d - want) < 1e-12 * sh.dgamma + 1e-18;
    }
    CHECK(monotone);
    CHECK(fabs(sh.dgamma / s.law.dt / (1e-2 * sqrt(4e-3)) - 1.0) < 0.5 / (double)q);
    /* the barostat's response time: the time to shear by 5e-4, within [t_col, t_acoustic] */
    const double t_col = s.law.dt / DEM_DT_FRACTION, gd = 1e-2 * sqrt(4e-3);
    NOTE("tau_p %.4g (t_col %.4g, 5e-4 / gammadot %.4g, t_acoustic %.4g)", sh.tau_p, t_col,
         5e-4 / gd, sh.t_acoustic);
    CHECK(sh.tau_p >= t_col && sh.tau_p <= sh.t_acoustic);
    CHECK_NEAR(dem_shear_barostat_time(1e-2 * sqrt(4e-3), t_col, 1e9), t_col, 0.0);
    CHECK_NEAR(dem_shear_barostat_time(2e-4 * sqrt(4e-3), t_col, 1e9), 5e-4 / (2e-4 * sqrt(4e-3)),
               1e-12);
    CHECK_NEAR(dem_shear_barostat_time(2e-5 * sqrt(4e-3), t_col, 166.0), 166.0, 0.0);
    dem_shear_release(&sh);
    dem_system_release(&s);
}

/* Boundary disks where the drive puts them at gamma = 0: x exactly the reference, y exactly
 * yc + Y H / H0 (the same expression the drive evaluates), no spin. */
static int boundary_at_reference(const struct dem_shear *sh, const struct dem_system *s)
{
    int ok = 1;
    const double h = sh->H / sh->H0;
    for (size_t b = 0; b < sh->n_boundary; b++) {
        const uint32_t i = sh->boundary[b];
        ok &= s->x[i] == sh->bx0[b] && s->y[i] == sh->yc + sh->bY[b] * h && s->w[i] == 0.0;
    }
    return ok;
}

static void test_dilute(void)
{
    struct dem_system s;
    lattice(&s, 16, 5.0, 0.3);
    struct dem_shear sh;
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    p.gamma_amp = 0.03; /* the side layers shift by at most 1.2 a: the gaps are 2.2 a */
    p.inertial = 1e-2;
    /* the drive, not the barostat, is under test: a slow one keeps the lattice apart (the
     * default, seeing no pressure, closes the cell within the cycle, as a barostat should) */
    p.barostat_time = 1e4;
    CHECK_EQ_INT(dem_shear_prepare(&sh, &s, &p), DEM_OK);
    CHECK_EQ_INT(dem_system_setup(&s, 0.3), DEM_OK);
    CHECK_EQ_INT(dem_shear_start(&sh, &s), DEM_OK);
    CHECK_EQ_INT(dem_observe_n_contacts(&s), 0);
    const size_t n = s.n;
    double *x0 = malloc(n * sizeof *x0), *y0 = malloc(n * sizeof *y0);
    memcpy(x0, s.x, n * sizeof *x0);
    memcpy(y0, s.y, n * sizeof *y0);
    const double H0 = sh.H;
    int rc = 0, max_tilt_seen = 0;
    uint64_t steps = 0;
    while (rc == 0) {
        rc = dem_shear_step(&sh, &s);
        steps++;
        if (sh.k == sh.n_quarter) {
            /* at gamma = Gamma the last (top) boundary disk has moved by Gamma Y H / H0 */
            const size_t b = sh.n_boundary - 1;
            const uint32_t i = sh.boundary[b];
            max_tilt_seen = fabs(s.x[i] - sh.bx0[b]) > 0.99 * p.gamma_amp * fabs(sh.bY[b]) &&
                            fabs(sh.bY[b]) > 0.4 * sh.H0;
        }
    }
    CHECK_EQ_INT(rc, 1);
    CHECK_EQ_INT(steps, 4 * sh.n_quarter);
    CHECK_EQ_INT(sh.cycle, 1);
    CHECK(max_tilt_seen);
    CHECK_EQ_INT(dem_observe_n_contacts(&s), 0);
    size_t moved = 0;
    for (size_t i = 0; i < n; i++)
        if (!s.is_driven[i])
            moved += s.x[i] != x0[i] || s.y[i] != y0[i] || s.vx[i] != 0.0 || s.vy[i] != 0.0;
    NOTE("dilute cell: %zu mobile disks, %zu moved over a cycle; H %.6f -> %.6f (no pressure)",
         n - sh.n_boundary, moved, H0, sh.H);
    CHECK_EQ_INT(moved, 0);
    CHECK(sh.H < H0);
    CHECK(sh.p_mobile == 0.0);
    CHECK(boundary_at_reference(&sh, &s));
    CHECK_EQ_INT(dem_shear_escaped(&sh, &s), -1);
    free(x0);
    free(y0);
    dem_shear_release(&sh);
    dem_system_release(&s);
}

static void test_dense_cell(void)
{
    /* a dense packing made quickly (pack.c), not the jamming protocol: the mechanics are the
     * same, and the test stays cheap under the sanitizers */
    struct dem_law law;
    dem_law_paper(&law, 0.1);
    struct dem_system js;
    CHECK_EQ_INT(dem_pack_dense(&js, 256, 0.85, 3, &law, 0.3), DEM_OK);
    const double p_packing = dem_observe_pressure(&js);
    struct dem_history hist;
    CHECK_EQ_INT(dem_history_collect(&js, &hist), DEM_OK);
    /* a fresh system holding the packing, as a packing file would give it */
    struct dem_system s;
    CHECK_EQ_INT(dem_system_init(&s, js.n), DEM_OK);
    memcpy(s.x, js.x, js.n * sizeof *s.x);
    memcpy(s.y, js.y, js.n * sizeof *s.y);
    memcpy(s.r, js.r, js.n * sizeof *s.r);
    s.box = js.box;
    s.law = law;
    struct dem_shear sh;
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    p.gamma_amp = 0.05;
    p.inertial = 1e-2;
    CHECK_EQ_INT(dem_shear_prepare(&sh, &s, &p), DEM_OK);
    CHECK_EQ_INT(dem_system_setup_history(&s, 0.3, &hist), DEM_OK);
    CHECK_EQ_INT(dem_shear_start(&sh, &s), DEM_OK);
    NOTE("dense cell N = 256: packing pressure %.5g, mobile-disk pressure of the cell %.5g, "
         "%zu boundary disks",
         p_packing, sh.p_mobile, sh.n_boundary);
    CHECK(p_packing > 0.0);
    CHECK_REL(sh.p_mobile, p_packing, 0.1);

    int at_ref = 1, spin = 0, vel_ok = 1, rc = 0;
    while (rc == 0) {
        rc = dem_shear_step(&sh, &s);
        if (sh.k == 2 * sh.n_quarter || rc == 1)
            at_ref &= boundary_at_reference(&sh, &s);
        for (size_t b = 0; b < sh.n_boundary; b++) {
            const uint32_t i = sh.boundary[b];
            spin |= s.w[i] != 0.0;
            /* the affine velocity field: vy / Y is the same for every boundary disk */
            const uint32_t i0 = sh.boundary[0];
            if (sh.k == sh.n_quarter / 2 && sh.bY[b] != 0.0 && sh.bY[0] != 0.0)
                vel_ok &= fabs(s.vy[i] / sh.bY[b] - s.vy[i0] / sh.bY[0]) <=
                          1e-12 * fabs(s.vy[i0] / sh.bY[0]) + 1e-300;
        }
    }
    CHECK_EQ_INT(rc, 1);
    CHECK(at_ref);
    CHECK(!spin);
    CHECK(vel_ok);
    CHECK_EQ_INT(dem_shear_escaped(&sh, &s), -1);
    NOTE("after one cycle: H / H0 = %.6f, P_mobile = %.5g", sh.H / sh.H0, sh.p_mobile);
    dem_shear_release(&sh);
    dem_system_release(&s);
    dem_history_release(&hist);
    dem_system_release(&js);
}

/* ---- the barostat: the pressure band and no motion of its own ---------------------------- */

/* A shear cell of a jammed packing (tests/data/shear: `demq-engine jam --n 256 --seed 1` at
 * mu = 0 and 0.5, P = 4e-3, springs kept), amplitude Gamma at I = 2e-3; barostat_time T (0: the
 * default; < 0: the law of 0.1.0, sqrt(t_acoustic t_cycle)). */
struct cell {
    struct dem_system s;
    struct dem_shear sh;
    double *x0; /* unwrapped x at the last cycle's start */
};

static void cell_open(struct cell *c, const char *packing, double gamma, double barostat_time)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", DEMQ_SHEAR_DATA, packing);
    struct dem_history hist;
    CHECK_EQ_INT(dem_packing_load(&c->s, path, &hist), DEM_OK);
    const double mu = strstr(packing, "mu0.5") ? 0.5 : 0.0;
    dem_law_paper(&c->s.law, mu);
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    p.gamma_amp = gamma;
    p.inertial = 2e-3;
    p.barostat_time = barostat_time > 0.0 ? barostat_time : 0.0;
    CHECK_EQ_INT(dem_shear_prepare(&c->sh, &c->s, &p), DEM_OK);
    if (barostat_time < 0.0)
        c->sh.tau_p = sqrt(c->sh.t_acoustic * c->sh.t_cycle);
    CHECK_EQ_INT(dem_system_setup_history(&c->s, 0.3, &hist), DEM_OK);
    CHECK_EQ_INT(dem_shear_start(&c->sh, &c->s), DEM_OK);
    c->x0 = malloc(c->s.n * sizeof *c->x0);
    dem_history_release(&hist);
}

static void cell_close(struct cell *c)
{
    free(c->x0);
    dem_shear_release(&c->sh);
    dem_system_release(&c->s);
}

/* One cycle; returns Dx2(1) of the mobile disks over it. */
static double cell_cycle(struct cell *c)
{
    struct dem_system *s = &c->s;
    for (size_t i = 0; i < s->n; i++)
        c->x0[i] = s->x[i] + s->ix[i] * s->box.lx;
    int rc = 0;
    while (rc == 0)
        rc = dem_shear_step(&c->sh, s);
    CHECK_EQ_INT(rc, 1);
    double sum = 0.0;
    size_t m = 0;
    for (size_t i = 0; i < s->n; i++)
        if (!s->is_driven[i]) {
            const double d = s->x[i] + s->ix[i] * s->box.lx - c->x0[i];
            sum += d * d;
            m++;
        }
    return sum / (double)m;
}

/* The worst relative deviations from P over `cycles` cycles after `warm` ones: in-cycle (every
 * step: below and above) and at the frames (gamma = 0 at the cycles' ends). */
struct band {
    double lo, hi, frame;
};

static struct band band_of(const char *packing, double gamma, double barostat_time, int warm,
                           int cycles)
{
    struct cell c;
    cell_open(&c, packing, gamma, barostat_time);
    for (int k = 0; k < warm; k++)
        cell_cycle(&c);
    const double P = c.sh.p.pressure;
    struct band b = {0.0, 0.0, 0.0};
    for (int k = 0; k < cycles; k++) {
        cell_cycle(&c);
        const double lo = c.sh.band_cycle.min / P - 1.0, hi = c.sh.band_cycle.max / P - 1.0;
        const double fr = fabs(c.sh.p_mobile / P - 1.0);
        b.lo = lo < b.lo ? lo : b.lo;
        b.hi = hi > b.hi ? hi : b.hi;
        b.frame = fr > b.frame ? fr : b.frame;
    }
    NOTE("%s, Gamma %g, tau_p %.4g: in-cycle [%+.1f%%, %+.1f%%], frames within %.2f%% "
         "(cycles %d-%d)",
         packing, gamma, c.sh.tau_p, 100.0 * b.lo, 100.0 * b.hi, 100.0 * b.frame, warm + 1,
         warm + cycles);
    cell_close(&c);
    return b;
}

/* The model's bands (MODEL.md 5: +-10% in the cycle, +-3% at the frames), asserted at N = 256,
 * which the default barostat reaches (docs/shear.md: -3.8% / +1.7% measured here); the law
 * of 0.1.0 (tau_p = sqrt(t_ac t_cycle), 244-247 here) fails both, which shows the test can. */
static void test_pressure_band(void)
{
    const char *packing[2] = {"jam256-mu0-s1.h5", "jam256-mu0.5-s1.h5"};
    for (int k = 0; k < 2; k++) {
        const struct band now = band_of(packing[k], 0.05, 0.0, 0, 2);
        CHECK(now.lo >= -DEM_SHEAR_CYCLE_TOL && now.hi <= DEM_SHEAR_CYCLE_TOL);
        CHECK(now.frame <= DEM_SHEAR_FRAME_TOL);
        const struct band old = band_of(packing[k], 0.05, -1.0, 0, 2);
        CHECK(old.lo < -DEM_SHEAR_CYCLE_TOL || old.hi > DEM_SHEAR_CYCLE_TOL);
        CHECK(old.frame > DEM_SHEAR_FRAME_TOL);
    }
}

/* No motion of its own: in a reversible case (small Gamma, friction) Dx2(1) with the barostat
 * is what it is with the cell's height held fixed from the same state on. The same comparison
 * tells a barostat that does inject motion: one that answers faster than a collision (tau_p =
 * t_col / 8) and so follows the contacts' oscillations. */
static void test_no_injection(void)
{
    struct cell a, b, c;
    cell_open(&a, "jam256-mu0.5-s1.h5", 0.005, 0.0);
    cell_open(&b, "jam256-mu0.5-s1.h5", 0.005, 0.0);
    cell_open(&c, "jam256-mu0.5-s1.h5", 0.005, 0.0);
    for (int k = 0; k < 2; k++) {
        cell_cycle(&a);
        cell_cycle(&b);
        cell_cycle(&c);
    }
    CHECK(a.sh.H == b.sh.H && a.sh.H == c.sh.H); /* the same run so far */
    b.sh.tau_p = 1e300;                          /* from here on: H fixed */
    b.sh.hrate_integral = 0.0;
    b.sh.hdot = 0.0;
    c.sh.tau_p = a.sh.tau_p / 8.0; /* from here on: too fast */
    c.sh.hrate_integral *= 8.0;    /* the same rate carried */
    double da = 0.0, db = 0.0, dc = 0.0;
    for (int k = 0; k < 2; k++) {
        da = cell_cycle(&a);
        db = cell_cycle(&b);
        dc = cell_cycle(&c);
        NOTE("reversible case (mu 0.5, Gamma 0.005), cycle %d: Dx2(1) %.3g with the barostat, "
             "%.3g at fixed H, %.3g with tau_p / 8 (H / H0 %.6f, %.6f, %.6f; P %.4g, %.4g, %.4g)",
             k + 3, da, db, dc, a.sh.H / a.sh.H0, b.sh.H / b.sh.H0, c.sh.H / c.sh.H0, a.sh.p_mobile,
             b.sh.p_mobile, c.sh.p_mobile);
    }
    CHECK(da <= 2.0 * db);
    CHECK(dc > 2.0 * db); /* the comparison can fail */
    cell_close(&a);
    cell_close(&b);
    cell_close(&c);
}

/* three disks in a row: fixed - mobile - mobile, plus a fixed disk touching only the fixed
 * one. With min_contacts 1 both mobile disks stay: z = (2 + 1) / 2 (the middle disk touches
 * the fixed one and the end one). With min_contacts 2 the end disk (1 contact) goes, which
 * leaves the middle one with 1: both go. */
static void test_coordination_fixed(void)
{
    struct dem_system s;
    CHECK_EQ_INT(dem_system_init(&s, 4), DEM_OK);
    dem_law_paper(&s.law, 0.1);
    s.box = (struct dem_box){0.0, 0.0, 40.0, 40.0};
    const double x[4] = {10.0, 11.99, 13.98, 8.01};
    for (int i = 0; i < 4; i++) {
        s.x[i] = x[i];
        s.y[i] = 10.0;
        s.r[i] = 1.0;
    }
    s.is_driven[0] = s.is_driven[3] = 1;
    CHECK_EQ_INT(dem_system_setup(&s, 0.3), DEM_OK);
    struct dem_coordination c;
    CHECK_EQ_INT(dem_observe_coordination_fixed(&s, 1, s.is_driven, &c), DEM_OK);
    CHECK_EQ_INT(c.n_contacts, 2); /* the fixed pair is not computed */
    CHECK_EQ_INT(c.n_kept, 2);
    CHECK_NEAR(c.z, 1.5, 0.0);
    CHECK_NEAR(c.rattler_fraction, 0.0, 0.0);
    CHECK_EQ_INT(dem_observe_coordination_fixed(&s, 2, s.is_driven, &c), DEM_OK);
    CHECK_EQ_INT(c.n_kept, 0);
    CHECK_NEAR(c.rattler_fraction, 1.0, 0.0);
    dem_system_release(&s);
}

static void test_too_small(void)
{
    struct dem_system s;
    lattice(&s, 4, 3.3, 0.1); /* 13.2 wide: needs 2 x 4 + 4 x 1.4 = 13.6 */
    struct dem_shear sh;
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    CHECK_EQ_INT(dem_shear_prepare(&sh, &s, &p), DEM_EINVAL);
    NOTE("refused: %s", s.errmsg);
    CHECK(strstr(s.errmsg, "too small") != NULL);
    dem_system_release(&s);
    char msg[256];
    p.gamma_amp = 1.5;
    CHECK_EQ_INT(dem_shear_check(&p, msg, sizeof msg), DEM_EINVAL);
    p.gamma_amp = 0.0;
    CHECK_EQ_INT(dem_shear_check(&p, msg, sizeof msg), DEM_EINVAL);
    p.gamma_amp = NAN;
    CHECK_EQ_INT(dem_shear_check(&p, msg, sizeof msg), DEM_EINVAL);
}

int main(void)
{
    test_strain_path();
    test_dilute();
    test_dense_cell();
    test_pressure_band();
    test_no_injection();
    test_coordination_fixed();
    test_too_small();
    return CHECK_SUMMARY();
}
