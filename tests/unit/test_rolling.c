/* test_rolling.c - a small disk on a frozen boundary against VERIFICATION.md rows C10 (a disk
 * launched sliding ends rolling at 2/3 of its speed, after the textbook distance) and C11 (on
 * an incline it rolls or slides with the textbook acceleration). Two-disk collisions are in
 * test_collision.c and test_oblique.c.
 *
 * Set-up. The boundary is a driven disk of radius 1e4 at rest at the origin of a periodic box
 * 1e5 x 1e5; the mobile disk (R = 1) sits on top of it. n = del / r, del = x_0 - x_1 (from the
 * boundary's centre to the disk's), the downhill tangent t = (n_y, -n_x). Before every step the
 * body acceleration (s.gx, s.gy) is set to g (-cos(a) n + sin(a) t) from the current positions,
 * so that the boundary acts as a flat plane inclined by a, whatever the curvature of the
 * boundary disk (C10: a = 0). The disk starts at the equilibrium overlap m g cos(a) / k_n.
 * Velocity v = v_0 . t; slip at the contact v_c = vtr . t = v + R w (MODEL.md 2); the disk rolls
 * when v_c = 0, i.e. w R = -v. Sticking: see C10.
 */
#include <string.h>

#include "check.h"
#include "dem.h"

#define PI 3.14159265358979323846
#define R_BOUNDARY 1e4
#define G 1e-4

struct frame {
    double nx, ny, tx, ty;
    double v, vc; /* v_0 . t and vtr . t */
};

static void frame_of(const struct dem_system *s, struct frame *f)
{
    double delx = s->x[0] - s->x[1], dely = s->y[0] - s->y[1];
    dem_box_min_image(&s->box, &delx, &dely);
    const double r = sqrt(delx * delx + dely * dely);
    f->nx = delx / r;
    f->ny = dely / r;
    f->tx = f->ny;
    f->ty = -f->nx;
    f->v = s->vx[0] * f->tx + s->vy[0] * f->ty;
    const double vn = s->vx[0] * f->nx + s->vy[0] * f->ny;
    const double wr = (s->r[0] * s->w[0] + s->r[1] * s->w[1]) / r;
    const double vtrx = s->vx[0] - vn * f->nx + dely * wr;
    const double vtry = s->vy[0] - vn * f->ny - delx * wr;
    f->vc = vtrx * f->tx + vtry * f->ty;
}

static void set_gravity(struct dem_system *s, double incline_rad)
{
    struct frame f;
    frame_of(s, &f);
    const double c = cos(incline_rad), sn = sin(incline_rad);
    s->gx = G * (-c * f.nx + sn * f.tx);
    s->gy = G * (-c * f.ny + sn * f.ty);
}

/* Disk 0 (mobile, R = 1) on top of disk 1 (driven boundary), moving along t at v0. */
static int slope_setup(struct dem_system *s, double mu, double incline_rad, double v0)
{
    int rc = dem_system_init(s, 2);
    if (rc)
        return rc;
    s->box = (struct dem_box){-5e4, -5e4, 1e5, 1e5};
    dem_law_paper(&s->law, mu);
    const double overlap = PI * DEM_R_SMALL * DEM_R_SMALL * G * cos(incline_rad) / s->law.kn;
    s->r[0] = DEM_R_SMALL;
    s->r[1] = R_BOUNDARY;
    s->is_driven[1] = 1;
    s->x[0] = 0.0;
    s->y[0] = R_BOUNDARY + DEM_R_SMALL - overlap;
    s->vx[0] = v0; /* t = (1, 0) at the top */
    set_gravity(s, incline_rad);
    rc = dem_system_setup(s, 0.1);
    if (rc)
        printf("setup failed: %s (%s)\n", dem_strerror(rc), s->errmsg);
    return rc;
}

/* One step under the gravity of the current geometry; a failure is reported. */
static int advance(struct dem_system *s, double incline_rad)
{
    set_gravity(s, incline_rad);
    const int rc = dem_system_step(s);
    if (rc)
        printf("step %llu failed: %s (%s)\n", (unsigned long long)s->step, dem_strerror(rc),
               s->errmsg);
    return rc;
}

/* C10: flat, v0 = 1e-2, w0 = 0, mu = 0.3. Coulomb sliding decelerates v at mu g and spins w
 * up at 2 mu g / R, so the slip v_c falls at 3 mu g and reaches 0 at t* = v0 / (3 mu g), after
 * 5 v0^2 / (18 mu g) = 0.92593: the rigid-contact sticking point, the row's "distance to
 * sticking". The Cundall-Strack spring leaves the Coulomb cap a little earlier, as soon as the
 * slip's damping force m gamma_t v_c falls below what the spring gains per step, i.e. at
 * v_c = 3 mu g m gamma_t / k_t, a time m gamma_t / k_t = 3.78 before t*; the remaining slip
 * then dies out exponentially (v_c reaches exactly 0 only ~60 time units later). So t* is taken
 * where the measured Coulomb-sliding slip line reaches zero, and the release of the cap is
 * checked at t* - m gamma_t / k_t (+- 2 dt: the first step whose half-step slip is below the
 * release value ends 0.5 to 1.5 dt after it). v_f is read once the spring has rung down. */
#define C10_STEPS 6000

static double c10_dist[C10_STEPS], c10_vc[C10_STEPS], c10_tq[C10_STEPS];

static void test_c10(void)
{
    const double mu = 0.3, v0 = 1e-2;
    struct dem_system s;
    const int rc = slope_setup(&s, mu, 0.0, v0);
    CHECK_EQ_INT(rc, 0);
    if (rc) {
        dem_system_release(&s);
        return;
    }
    const double x0 = s.x[0], y0 = s.y[0], dt = s.law.dt, m = PI * DEM_R_SMALL * DEM_R_SMALL;
    struct frame f;
    frame_of(&s, &f);
    for (long k = 0; k < C10_STEPS; k++) {
        if (advance(&s, 0.0)) {
            CHECK(0);
            break;
        }
        frame_of(&s, &f);
        c10_dist[k] = hypot(s.x[0] - x0, s.y[0] - y0);
        c10_vc[k] = f.vc;
        c10_tq[k] = fabs(s.tq[0]);
    }
    /* the slip line of Coulomb sliding, from two steps well inside it (t = 9.7 and 58) */
    const long ka = 200, kb = 1200;
    const double rate = (c10_vc[ka] - c10_vc[kb]) / ((double)(kb - ka) * dt);
    const double t_star = (double)(kb + 1) * dt + c10_vc[kb] / rate;
    const double u = t_star / dt - 1.0; /* step index of t* (step k ends at (k + 1) dt) */
    const long k0 = (long)floor(u);
    double dist = -1.0;
    if (k0 >= 0 && k0 + 1 < C10_STEPS)
        dist = c10_dist[k0] + (u - (double)k0) * (c10_dist[k0 + 1] - c10_dist[k0]);
    /* the first step whose friction torque drops below the previous (sliding: it creeps up by
     * 1e-8 a step as the centrifugal relief of the normal force fades) */
    long k_rel = -1;
    for (long k = kb; k < C10_STEPS && k_rel < 0; k++)
        if (c10_tq[k] < (1.0 - 1e-4) * c10_tq[k - 1])
            k_rel = k;
    const double t_rel = (double)(k_rel + 1) * dt;
    const double t_rel_want = t_star - m * s.law.gamma_t / s.law.kt;
    const double v_f = f.v, wr_f = s.w[0] * s.r[0];
    NOTE("C10: slip falls at %.6f mu g while sliding (3 in theory); zero slip at t* = %.4f "
         "(%.4f in theory), distance %.5f (want 0.92593, 0.5%%)",
         rate / (mu * G), t_star, v0 / (3.0 * mu * G), dist);
    NOTE("C10: the cap releases at t = %.4f (want t* - m gamma_t / k_t = %.4f +- 2 dt), "
         "distance %.5f",
         t_rel, t_rel_want, k_rel >= 0 ? c10_dist[k_rel] : -1.0);
    NOTE("C10: v_f / v0 = %.8f (want 2/3, 1e-4 rel), (w_f R + v_f) / v_f = %.3g", v_f / v0,
         (wr_f + v_f) / v_f);
    CHECK_REL(dist, 0.92593, 0.005);
    CHECK(k_rel > 0);
    CHECK_NEAR(t_rel, t_rel_want, 2.0 * dt);
    CHECK_REL(v_f, 2.0 / 3.0 * v0, 1e-4);
    CHECK_NEAR(wr_f, -v_f, 1e-4 * fabs(v_f));
    dem_system_release(&s);
}

/* C11: from rest on an incline a; acceleration along t over steps [k1, k2), after the start-up
 * ring-down of the tangential spring. Rolling: a = 2/3 g sin(a), needs mu >= tan(a) / 3.
 * Sliding: a = g (sin(a) - mu cos(a)). */
static void c11_run(double incline_deg, double mu, double want, int is_rolling)
{
    const double a = incline_deg * PI / 180.0;
    const long k1 = 2000, k2 = 6000;
    struct dem_system s;
    const int rc = slope_setup(&s, mu, a, 0.0);
    CHECK_EQ_INT(rc, 0);
    if (rc) {
        dem_system_release(&s);
        return;
    }
    struct frame f;
    double v1 = 0.0;
    for (long k = 0; k < k2; k++) {
        if (k == k1) {
            frame_of(&s, &f);
            v1 = f.v;
        }
        if (advance(&s, a)) {
            CHECK(0);
            break;
        }
    }
    frame_of(&s, &f);
    const double acc = (f.v - v1) / ((double)(k2 - k1) * s.law.dt);
    NOTE("C11: %.0f deg, mu %.2f: a / g = %.6f (want %.5f, 0.1%%), slip / v = %.3g (%s)",
         incline_deg, mu, acc / G, want, f.vc / f.v, is_rolling ? "rolls" : "slides");
    CHECK_REL(acc / G, want, 1e-3);
    if (is_rolling)
        CHECK(fabs(f.vc) <= 1e-6 * fabs(f.v));
    else
        CHECK(f.vc > 0.5 * f.v);
    dem_system_release(&s);
}

static void test_c11(void)
{
    c11_run(30.0, 0.3, 1.0 / 3.0, 1);
    c11_run(30.0, 0.1, 0.41340, 0);
    c11_run(20.0, 0.13, 0.22801, 1);
}

int main(void)
{
    test_c10();
    test_c11();
    return CHECK_SUMMARY();
}
