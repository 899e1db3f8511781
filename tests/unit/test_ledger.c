/* test_ledger.c - VERIFICATION C12 and C13 on 50 frictional disks colliding in a periodic box:
 * total momentum is conserved to 1e-12 (relative to sum m |v|), and the energy ledger closes
 * to 1e-3 of the initial energy.
 *
 * The ledger is computed here, from the public state, independently of the force kernel:
 * kinetic (translational + rotational) + normal elastic (kn delta^2 / 2) + normal damping
 * dissipated (meff gamma_n (v_rel . n)^2 dt) + the work the tangential contact forces took out
 * of the disks' motion, sum dt (-F_t . v_slip). The last one is the tangential spring's stored
 * energy (kt |s|^2 / 2) plus what tangential damping, Coulomb sliding and the springs dropped
 * at contact opening dissipated; those are reported separately. F_t is rebuilt from the
 * stored spring: after the update, F_t = -(kt s + meff gamma_t v_slip), capped or not.
 * Forces are rebuilt with the half-step velocities the engine used; the work they do is taken
 * with the full-step velocities of the same instant, the midpoint of the interval over which
 * velocity Verlet applies that force (half kick after it, half kick before the next). At a step
 * boundary only half of the newest evaluation's impulse has acted, so the ledger counts the
 * accumulated work minus half of the newest contribution.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"

struct ledger {
    double elastic_n, spring_t;      /* stored now */
    double damp_n, work_t;           /* accumulated */
    double last_damp_n, last_work_t; /* the newest evaluation's contributions */
    double damp_t, slide_and_open;   /* the split of work_t - spring_t, for the record */
};

struct vel {
    double *vx, *vy, *w;
};

/* Relative normal velocity and contact slip velocity of pair (i, j) with velocities v. */
static void relative(const struct dem_system *s, const struct vel *v, uint32_t i, uint32_t j,
                     double nx, double ny, double *vn, double *ux, double *uy)
{
    double vrx = v->vx[i] - v->vx[j], vry = v->vy[i] - v->vy[j];
    *vn = vrx * nx + vry * ny;
    /* slip velocity of the contact point: relative velocity minus its normal part, plus the
     * spins' contribution (R_i w_i + R_j w_j) times the tangent (ny, -nx) */
    double wr = s->r[i] * v->w[i] + s->r[j] * v->w[j];
    *ux = vrx - *vn * nx + wr * ny;
    *uy = vry - *vn * ny - wr * nx;
}

/* One pass over the contacts of a force evaluation: half = the velocities it used,
 * full = the velocities at the same instant. */
static void account(const struct dem_system *s, const struct vel *half, const struct vel *full,
                    struct ledger *L)
{
    const struct dem_law *law = &s->law;
    L->elastic_n = 0.0;
    L->spring_t = 0.0;
    L->last_damp_n = 0.0;
    L->last_work_t = 0.0;
    for (uint32_t i = 0; i < s->n; i++)
        DEM_NL_ROW(&s->nl, i, k)
        {
            if (!s->nl.is_touching[k])
                continue;
            uint32_t j = s->nl.j[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
            dem_box_min_image(&s->box, &dx, &dy);
            double r = sqrt(dx * dx + dy * dy);
            double nx = dx / r, ny = dy / r;
            double delta = s->r[i] + s->r[j] - r;
            double meff = s->m[i] * s->m[j] / (s->m[i] + s->m[j]);
            double vn, ux, uy, vnf, uxf, uyf;
            relative(s, half, i, j, nx, ny, &vn, &ux, &uy);
            relative(s, full, i, j, nx, ny, &vnf, &uxf, &uyf);
            double ftx = -(law->kt * s->nl.sx[k] + meff * law->gamma_t * ux);
            double fty = -(law->kt * s->nl.sy[k] + meff * law->gamma_t * uy);
            double s2 = s->nl.sx[k] * s->nl.sx[k] + s->nl.sy[k] * s->nl.sy[k];
            L->elastic_n += 0.5 * law->kn * delta * delta;
            L->spring_t += 0.5 * law->kt * s2;
            L->last_damp_n += law->dt * meff * law->gamma_n * vn * vnf;
            L->last_work_t += -law->dt * (ftx * uxf + fty * uyf);
            /* tangential damping of the contacts that stick (below the Coulomb cap) */
            double fn = fabs(law->kn * delta - meff * law->gamma_n * vn);
            if (hypot(ftx, fty) < (1.0 - 1e-9) * law->mu * fn)
                L->damp_t += law->dt * meff * law->gamma_t * (ux * uxf + uy * uyf);
        }
    L->damp_n += L->last_damp_n;
    L->work_t += L->last_work_t;
    L->slide_and_open = L->work_t - L->spring_t - L->damp_t;
}

static double total(const struct dem_system *s, const struct ledger *L)
{
    return dem_observe_kinetic(s) + L->elastic_n + (L->damp_n - 0.5 * L->last_damp_n) +
           (L->work_t - 0.5 * L->last_work_t);
}

static void momentum(const struct dem_system *s, double p[2], double *scale)
{
    p[0] = p[1] = *scale = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        p[0] += s->m[i] * s->vx[i];
        p[1] += s->m[i] * s->vy[i];
        *scale += s->m[i] * sqrt(s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i]);
    }
}

int main(void)
{
    struct dem_system s;
    const size_t n = 50;
    CHECK_EQ_INT(dem_system_init(&s, n), DEM_OK);
    dem_law_paper(&s.law, 0.3);
    /* a 10 x 5 lattice of mixed disks with random velocities and spins, phi about 0.35 */
    const double l = 20.0;
    s.box = (struct dem_box){0.0, 0.0, 2.0 * l, l};
    struct dem_rng g;
    dem_rng_seed(&g, 12);
    for (size_t i = 0; i < n; i++) {
        s.r[i] = (i % 3 == 0) ? DEM_R_LARGE : DEM_R_SMALL;
        s.x[i] = 4.0 * (double)(i % 10) + 2.0 + 0.3 * dem_rng_uniform(&g);
        s.y[i] = 4.0 * (double)(i / 10) + 2.0 + 0.3 * dem_rng_uniform(&g);
        s.vx[i] = 0.05 * (dem_rng_uniform(&g) - 0.5);
        s.vy[i] = 0.05 * (dem_rng_uniform(&g) - 0.5);
        s.w[i] = 0.05 * (dem_rng_uniform(&g) - 0.5);
    }
    CHECK_EQ_INT(dem_system_setup(&s, 0.3), DEM_OK);

    double p0[2], scale0;
    momentum(&s, p0, &scale0);
    struct ledger L = {0};
    struct vel full = {s.vx, s.vy, s.w};
    struct vel half = {malloc(n * sizeof(double)), malloc(n * sizeof(double)),
                       malloc(n * sizeof(double))};
    account(&s, &full, &full, &L); /* no contacts at the start: only stored terms matter */
    L.damp_n = L.work_t = L.damp_t = L.last_damp_n = L.last_work_t = 0.0;
    const double e0 = total(&s, &L);
    double worst_e = 0.0, worst_p = 0.0;
    size_t max_contacts = 0;
    const int steps = 40000;
    for (int k = 0; k < steps; k++) {
        dem_integrate_first(&s);
        CHECK_EQ_INT(dem_system_forces(&s, 1), DEM_OK);
        memcpy(half.vx, s.vx, n * sizeof(double));
        memcpy(half.vy, s.vy, n * sizeof(double));
        memcpy(half.w, s.w, n * sizeof(double));
        dem_integrate_second(&s);
        account(&s, &half, &full, &L);
        size_t c = dem_observe_n_contacts(&s);
        max_contacts = c > max_contacts ? c : max_contacts;
        double e = total(&s, &L);
        worst_e = fmax(worst_e, fabs(e - e0) / e0);
        double p[2], scale;
        momentum(&s, p, &scale);
        worst_p = fmax(worst_p, hypot(p[0] - p0[0], p[1] - p0[1]) / scale0);
    }
    const double ke = dem_observe_kinetic(&s);
    NOTE("E0 %.6e, kinetic now %.6e; dissipated: normal damping %.4e, tangential damping of "
         "sticking contacts %.4e, sliding + opened springs %.4e; stored spring %.3e",
         e0, ke, L.damp_n, L.damp_t, L.slide_and_open, L.spring_t);
    NOTE("worst ledger error %.3e of E0, worst momentum change %.3e of sum m|v|, up to %zu "
         "contacts at once",
         worst_e, worst_p, max_contacts);
    CHECK(ke < 0.9 * e0);  /* the disks did collide and dissipate */
    CHECK(L.damp_t > 0.0); /* friction acted */
    CHECK(max_contacts >= 2);
    CHECK(L.slide_and_open > -1e-3 * e0); /* dissipation is not negative */
    CHECK(worst_e <= 1e-3);
    CHECK(worst_p <= 1e-12);
    free(half.vx);
    free(half.vy);
    free(half.w);
    dem_system_release(&s);
    return CHECK_SUMMARY();
}
