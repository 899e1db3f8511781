/* jam.c - jammed packings by the paper's quasi-static isotropic compression (MODEL.md section
 * 4): a random overlap-free start below phi = 0.1, then affine compression steps of dphi, each
 * followed by a relaxation at fixed box, until the relaxed pressure reaches the target.
 *
 * The protocol, exactly:
 *   1. N disks (N/2 small, N/2 large) are placed by random sequential addition at phi_start,
 *      large ones first, and stored in Morton order of their cell (memory locality; ids follow
 *      the storage order).
 *   2. A compression step rescales box and positions about the origin so that phi grows by
 *      dphi, and sets every velocity and spin to zero (the relaxation starts from rest).
 *      Tangential springs of touching pairs are kept. Below phi_fine = 0.7, far below jamming
 *      for any friction (random loose packing of disks is near 0.77), the increments are
 *      dphi_coarse = 20 dphi: the MODEL.md allowance for the low-phi part, which only makes a
 *      random stress-free start for the fine steps that matter.
 *   3. The relaxation runs the model's DEM dynamics (friction on) plus a weak background
 *      viscous damping (rate `damping` = 0.01 per unit time, on velocity and spin; the contact
 *      dashpot's is 0.34), because the dashpot damps only the fast modes: the slow collective
 *      modes near jamming would take longer than any run to settle with contact damping alone.
 *      It ends when either
 *        - no pair overlaps, or the contact pressure is below pressure_zero = 1e-2 of the
 *          target (the unbalanced stress is released at the resolution the target is
 *          controlled to: unjammed, relaxed pressure 0), or
 *        - the packing is static: every net force |F_i| and torque |tau_i| / R_S is below
 *          force_tol x f_mean and the kinetic energy per disk below ke_tol x f_mean^2 / kn,
 *          with f_mean = sum_c F_c . del_c / sum_c |del_c| the mean normal contact force.
 *      force_tol = 1e-4 is enough for the intermediate states (their residual forces move a
 *      disk by ~1e-4 of an overlap, far below what the next dphi does); the returned packing
 *      is relaxed further, to final_force_tol = 1e-7, so that it is static to the precision of
 *      the tests (Love identity, stress symmetry).
 *   4. While no contact exists nothing moves between steps (velocities are zero), so a run of
 *      contact-free compression steps is taken as one affine jump to the last grid value
 *      phi_start + k dphi that creates no overlap: the same protocol, without its cost.
 *   5. Once the relaxed pressure exceeds the target by more than the tolerance, the last
 *      increment is bisected (from the state before it) until the relaxed pressure lands within
 *      pressure_tol of the target.
 * The result is a pure function of the parameters and the seed. docs/jamming.md says why the
 * thresholds are enough.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core_internal.h"
#include "dem_protocol.h"

#define JAM_CHECK_EVERY 10 /* steps between two relaxation checks */
#define JAM_MAX_BISECTIONS 40

void dem_jam_defaults(struct dem_jam_params *p)
{
    *p = (struct dem_jam_params){.n = 5000,
                                 .mu = 0.0,
                                 .seed = 1,
                                 .pressure = 4e-3,
                                 .pressure_tol = 0.02,
                                 .dphi = 2e-4,
                                 .phi_fine = 0.7,
                                 .dphi_coarse = 4e-3,
                                 .phi_start = 0.08,
                                 .relaxation = DEM_JAM_FIRE,
                                 .damping = 0.01,
                                 .fire_dt_max = 10.0,
                                 .fire_alpha_start = 0.01,
                                 .force_tol = 1e-4,
                                 .final_force_tol = 1e-7,
                                 .ke_tol = 1e-8,
                                 .pressure_zero = 1e-2,
                                 .max_relax_steps = 2000000,
                                 .phi_max = 0.95,
                                 .skin = 0.3};
}

int dem_jam_check(const struct dem_jam_params *p, char *errmsg, size_t size)
{
    const char *bad = NULL;
    if (!(p->mu >= 0.0) || !isfinite(p->mu))
        bad = "mu must be a finite number >= 0";
    else if (p->n < 2 || p->n > 50000000)
        bad = "n must be between 2 and 5e7";
    else if (!(p->pressure > 0.0) || !isfinite(p->pressure))
        bad = "the pressure must be > 0";
    else if (!(p->pressure_tol > 0.0 && p->pressure_tol < 0.5))
        bad = "the pressure tolerance must be in (0, 0.5)";
    else if (!(p->dphi > 0.0 && p->dphi <= 0.01))
        bad = "dphi must be in (0, 0.01]";
    else if (!(p->dphi_coarse >= p->dphi) ||
             fabs(p->dphi_coarse / p->dphi - llround(p->dphi_coarse / p->dphi)) > 1e-9)
        bad = "dphi_coarse must be a whole multiple of dphi";
    else if (!(p->phi_fine >= 0.0 && p->phi_fine < 1.0))
        bad = "phi_fine must be in [0, 1)";
    else if (!(p->phi_start > 0.0 && p->phi_start < 0.1))
        bad = "the start packing fraction must be in (0, 0.1)";
    else if (p->relaxation != DEM_JAM_FIRE && p->relaxation != DEM_JAM_VISCOUS)
        bad = "the relaxation must be FIRE or viscous";
    else if (!(p->damping >= 0.0) || !isfinite(p->damping))
        bad = "the damping rate must be >= 0";
    else if (!(p->fire_dt_max >= 1.0 && p->fire_dt_max <= 50.0))
        bad = "the largest FIRE time step must be 1 to 50 model time steps";
    else if (!(p->fire_alpha_start >= 0.0 && p->fire_alpha_start < 1.0))
        bad = "FIRE's starting alpha must be in [0, 1)";
    else if (!(p->force_tol > 0.0) || !(p->final_force_tol > 0.0) || !(p->ke_tol > 0.0))
        bad = "the relaxation tolerances must be > 0";
    else if (!(p->phi_max > p->phi_start && p->phi_max < 1.0))
        bad = "phi_max must be in (phi_start, 1)";
    else if (!(p->skin > 0.0))
        bad = "the skin must be > 0";
    if (bad)
        snprintf(errmsg, size, "%s", bad);
    return bad ? DEM_EINVAL : DEM_OK;
}

/* ---- the random start ---------------------------------------------------------------- */

struct placed {
    uint32_t key;
    uint32_t index;
};

static int cmp_placed(const void *a, const void *b)
{
    const struct placed *x = a, *y = b;
    if (x->key != y->key)
        return (x->key > y->key) - (x->key < y->key);
    return (x->index > y->index) - (x->index < y->index);
}

/* Random sequential addition into an empty system of n disks; fills x, y, r, type. */
static int place_random(struct dem_system *s, const struct dem_jam_params *p)
{
    const size_t n = s->n, n_large = n / 2;
    double area = 0.0;
    for (size_t i = 0; i < n; i++) {
        s->r[i] = i < n_large ? DEM_R_LARGE : DEM_R_SMALL;
        area += DEM_PI * s->r[i] * s->r[i];
    }
    const double l = sqrt(area / p->phi_start);
    s->box = (struct dem_box){0.0, 0.0, l, l};
    const size_t nc = (size_t)floor(l / (2.0 * DEM_R_LARGE));
    if (nc < 3) {
        snprintf(s->errmsg, sizeof s->errmsg, "n = %zu is too small for a periodic box", n);
        return DEM_EINVAL;
    }
    const double cs = l / (double)nc;
    uint32_t *head = malloc(nc * nc * sizeof *head), *next = malloc(n * sizeof *next);
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y), *r = malloc(n * sizeof *r);
    struct placed *order = malloc(n * sizeof *order);
    int rc = (head && next && x && y && r && order) ? DEM_OK : DEM_ENOMEM;
    struct dem_rng g;
    dem_rng_seed(&g, p->seed);
    for (size_t c = 0; rc == DEM_OK && c < nc * nc; c++)
        head[c] = UINT32_MAX;
    for (size_t i = 0; rc == DEM_OK && i < n; i++) {
        int ok = 0;
        for (int attempt = 0; attempt < 1000000 && !ok; attempt++) {
            x[i] = l * dem_rng_uniform(&g);
            y[i] = l * dem_rng_uniform(&g);
            size_t a = (size_t)(x[i] / cs), b = (size_t)(y[i] / cs);
            a = a < nc ? a : nc - 1;
            b = b < nc ? b : nc - 1;
            ok = 1;
            for (size_t db = 0; db < 3 && ok; db++)
                for (size_t da = 0; da < 3 && ok; da++) {
                    size_t c = ((b + nc - 1 + db) % nc) * nc + (a + nc - 1 + da) % nc;
                    for (uint32_t j = head[c]; j != UINT32_MAX && ok; j = next[j]) {
                        double dx = x[i] - x[j], dy = y[i] - y[j];
                        dem_box_min_image(&s->box, &dx, &dy);
                        double d = s->r[i] + s->r[j];
                        ok = dx * dx + dy * dy >= d * d;
                    }
                }
            if (ok) {
                size_t c = b * nc + a;
                next[i] = head[c];
                head[c] = (uint32_t)i;
                order[i].key = dem_system_morton((uint32_t)a, (uint32_t)b);
                order[i].index = (uint32_t)i;
            }
        }
        if (!ok) {
            snprintf(s->errmsg, sizeof s->errmsg, "no room for disk %zu at phi %g", i,
                     p->phi_start);
            rc = DEM_EINVAL;
        }
    }
    if (rc == DEM_OK) {
        memcpy(r, s->r, n * sizeof *r);
        qsort(order, n, sizeof *order, cmp_placed);
        for (size_t k = 0; k < n; k++) {
            uint32_t i = order[k].index;
            s->x[k] = x[i];
            s->y[k] = y[i];
            s->r[k] = r[i];
            s->type[k] = r[i] == DEM_R_LARGE ? 2 : 1;
            s->id[k] = (int64_t)k + 1;
        }
    }
    free(head);
    free(next);
    free(x);
    free(y);
    free(r);
    free(order);
    return rc;
}

/* ---- compression and relaxation -------------------------------------------------------- */

/* The compression step: affine rescaling to phi_new, disks at rest, and the forces of the new
 * configuration (no time passes, so the springs are read, not advanced). */
static int set_phi(struct dem_system *s, double *phi, double phi_new)
{
    dem_system_scale(s, sqrt(*phi / phi_new));
    *phi = phi_new;
    for (size_t i = 0; i < s->n; i++)
        s->vx[i] = s->vy[i] = s->w[i] = 0.0;
    return dem_system_forces(s, 0);
}

/* Mean normal contact force, sum_c F_c . del_c / sum_c |del_c| over touching pairs. */
static double mean_contact_force(const struct dem_system *s)
{
    double sum_r = 0.0;
    const struct dem_neigh *nl = &s->nl;
    for (size_t i = 0; i < s->n; i++)
        DEM_NL_ROW(nl, i, k)
    if (nl->is_touching[k]) {
        double dx = s->x[i] - s->x[nl->j[k]], dy = s->y[i] - s->y[nl->j[k]];
        dem_box_min_image(&s->box, &dx, &dy);
        sum_r += sqrt(dx * dx + dy * dy);
    }
    return sum_r > 0.0 ? (s->virial[0] + s->virial[3]) / sum_r : 0.0;
}

/* The force scale of the target pressure, f_target = P_target 2 R_S (the mean contact force is of
 * that order at the target). Below JAM_FORCE_FLOOR x f_target a mean contact force is noise:
 * disks that merely touch at the rounding level of their coordinates (forces ~ kn x 1e-14) are
 * an unjammed state, and tolerances relative to such a force could never be met. */
#define JAM_FORCE_FLOOR 1e-6

static int is_static(const struct dem_system *s, double force_tol, double ke_tol, double f_floor)
{
    double f = mean_contact_force(s);
    if (f < f_floor)
        f = f_floor;
    const double fmax = force_tol * f, tmax = force_tol * f * DEM_R_SMALL;
    double ke = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        /* the damping force is part of F: at rest it vanishes */
        if (fabs(s->fx[i]) > fmax || fabs(s->fy[i]) > fmax || fabs(s->tq[i]) > tmax)
            return 0;
        ke += 0.5 * s->m[i] * (s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i]) +
              0.25 * s->m[i] * s->r[i] * s->r[i] * s->w[i] * s->w[i];
    }
    return ke / (double)s->n < ke_tol * f * f / s->law.kn;
}

enum { RELAXED_UNJAMMED = 1, RELAXED_STATIC = 2 };

static double contact_pressure(const struct dem_system *s)
{
    return 0.5 * (s->virial[0] + s->virial[3]) / (s->box.lx * s->box.ly);
}

double dem_jam_progress(const struct dem_jam *jam)
{
    static const double mus[] = {0.0, 0.01, 0.03, 0.055, 0.1, 0.2, 0.3, 1.0};
    static const double phis[] = {0.850, 0.847, 0.841, 0.833, 0.831, 0.817, 0.813, 0.780};
    const struct dem_jam_params *p = &jam->p;
    if (jam->phase == DEM_JAM_DONE)
        return 1.0;
    if (jam->phase == DEM_JAM_FINAL)
        return 0.95;
    if (jam->relaxed_pressure > 0.0) {
        const double f = log(jam->relaxed_pressure / (p->pressure_zero * p->pressure)) /
                         log(1.0 / p->pressure_zero);
        return 0.8 + 0.1 * fmin(fmax(f, 0.0), 1.0);
    }
    double phi_0 = phis[7];
    for (int k = 0; k < 7; k++)
        if (p->mu < mus[k + 1]) {
            const double w = (p->mu - mus[k]) / (mus[k + 1] - mus[k]);
            phi_0 = phis[k] + w * (phis[k + 1] - phis[k]);
            break;
        }
    const double f = (jam->phi - p->phi_fine) / (phi_0 - p->phi_fine);
    return 0.8 * fmin(fmax(f, 0.0), 1.0);
}

double dem_jam_pressure(const struct dem_jam *jam)
{
    return jam->s.n ? contact_pressure(&jam->s) : 0.0;
}

/* FIRE (Bitzek et al., PRL 97, 170201, 2006), its published constants but for the starting
 * alpha (a parameter, 0.01 by default, not 0.1: docs/jamming.md). The time step never falls
 * below the model's: that one resolves a collision; smaller ones only slow the search. */
#define FIRE_N_DELAY 5
#define FIRE_F_INC 1.1
#define FIRE_F_DEC 0.5
#define FIRE_F_ALPHA 0.99

/* After a DEM step: the power P = sum F . v + tau w decides. Going downhill (P > 0), the
 * velocities turn toward the forces, v <- (1 - alpha) v + alpha |v| F / |F| (spins as velocities
 * w R against forces tau / R), and after FIRE_N_DELAY such steps the time step grows and alpha
 * shrinks; uphill, every disk stops, the time step shrinks and alpha starts over. The sums run
 * over the disks in order, one thread, so the result does not depend on the thread count. */
static void fire_control(struct dem_system *s, struct dem_jam_relax *rx, double dt0, double dt_max,
                         double alpha_start)
{
    double power = 0.0, vv = 0.0, ff = 0.0;
    const size_t n = s->n;
    for (size_t i = 0; i < n; i++) {
        const double wr = s->w[i] * s->r[i], tr = s->tq[i] / s->r[i];
        power += s->fx[i] * s->vx[i] + s->fy[i] * s->vy[i] + s->tq[i] * s->w[i];
        vv += s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i] + wr * wr;
        ff += s->fx[i] * s->fx[i] + s->fy[i] * s->fy[i] + tr * tr;
    }
    double dt = rx->dt;
    if (power > 0.0) {
        const double a = rx->alpha, b = 1.0 - a, c = ff > 0.0 ? a * sqrt(vv / ff) : 0.0;
        for (size_t i = 0; i < n; i++) {
            s->vx[i] = b * s->vx[i] + c * s->fx[i];
            s->vy[i] = b * s->vy[i] + c * s->fy[i];
            s->w[i] = b * s->w[i] + c * s->tq[i] / (s->r[i] * s->r[i]);
        }
        if (++rx->n_positive > FIRE_N_DELAY) {
            dt = dt * FIRE_F_INC < dt_max ? dt * FIRE_F_INC : dt_max;
            rx->alpha *= FIRE_F_ALPHA;
        }
    } else {
        for (size_t i = 0; i < n; i++)
            s->vx[i] = s->vy[i] = s->w[i] = 0.0;
        rx->n_positive = 0;
        rx->alpha = alpha_start;
        dt = dt * FIRE_F_DEC > dt0 ? dt * FIRE_F_DEC : dt0;
    }
    if (dt != rx->dt) {
        rx->dt = dt;
        dem_system_set_dt(s, dt);
    }
}

/* The model's time step, which FIRE departs from during a relaxation only. */
static double model_dt(const struct dem_jam *jam)
{
    struct dem_law law;
    dem_law_paper(&law, jam->p.mu);
    return law.dt;
}

static void relax_begin(struct dem_jam *jam, double force_tol, uint64_t max_steps)
{
    jam->r.n_relaxations++;
    jam->rx = (struct dem_jam_relax){.force_tol = force_tol,
                                     .max_steps = max_steps,
                                     .dt = jam->s.law.dt,
                                     .alpha = jam->p.fire_alpha_start};
}

/* One check of the relaxation in progress and, unless it has ended, JAM_CHECK_EVERY more
 * steps: 0 going on, RELAXED_* ended, negative on error. A relaxation ends with the model's
 * time step back in place. */
static int relax_block(struct dem_jam *jam)
{
    struct dem_system *s = &jam->s;
    struct dem_jam_relax *rx = &jam->rx;
    const struct dem_jam_params *p = &jam->p;
    int ended = 0;
    if (rx->k > rx->max_steps) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "relaxation at phi %.6f did not converge in %llu steps",
                 dem_observe_packing_fraction(s), (unsigned long long)rx->max_steps);
        return DEM_EINVAL;
    }
    if (dem_observe_n_contacts(s) == 0 || contact_pressure(s) < p->pressure_zero * p->pressure)
        ended = RELAXED_UNJAMMED;
    else if (is_static(s, rx->force_tol, p->ke_tol,
                       JAM_FORCE_FLOOR * 2.0 * DEM_R_SMALL * p->pressure))
        ended = RELAXED_STATIC;
    if (ended) {
        const double dt0 = model_dt(jam);
        if (s->law.dt != dt0)
            dem_system_set_dt(s, dt0);
        rx->dt = dt0;
        return ended;
    }
    if (p->relaxation == DEM_JAM_VISCOUS) {
        int rc = dem_system_run(s, JAM_CHECK_EVERY);
        if (rc)
            return rc;
    } else {
        const double dt0 = model_dt(jam);
        for (int i = 0; i < JAM_CHECK_EVERY; i++) {
            int rc = dem_system_step(s);
            if (rc)
                return rc;
            fire_control(s, rx, dt0, p->fire_dt_max * dt0, p->fire_alpha_start);
        }
    }
    rx->k += JAM_CHECK_EVERY;
    jam->r.n_dem_steps += JAM_CHECK_EVERY;
    return 0;
}

/* The largest factor c <= 1 such that scaling all distances by c makes no pair overlap:
 * max over pairs of (r_i + r_j) / d. Pairs outside the list are farther than r_i + r_j + skin,
 * so for them the ratio is below (2 r_max) / (2 r_max + skin): that bound is returned when no
 * listed pair comes closer. */
static double touching_factor(struct dem_system *s)
{
    dem_neigh_build(s);
    const struct dem_neigh *nl = &s->nl;
    double rmax = 0.0, c = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        rmax = s->r[i] > rmax ? s->r[i] : rmax;
        DEM_NL_ROW(nl, i, k)
        {
            uint32_t j = nl->j[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
            dem_box_min_image(&s->box, &dx, &dy);
            double ratio = (s->r[i] + s->r[j]) / sqrt(dx * dx + dy * dy);
            c = ratio > c ? ratio : c;
        }
    }
    double bound = 2.0 * rmax / (2.0 * rmax + nl->skin);
    return c > bound ? c : bound;
}

/* Compression steps that create no overlap are taken as one affine jump. */
static int jump(struct dem_jam *jam)
{
    struct dem_system *s = &jam->s;
    const struct dem_jam_params *p = &jam->p;
    for (;;) {
        const double c = touching_factor(s);
        if (c >= 1.0)
            return DEM_OK;
        /* largest k with phi_start + (k_grid + k) dphi < phi / c^2, with a margin for the
         * rounding of the scaling */
        const double phi_touch = jam->phi / (c * c);
        uint64_t k = 0;
        while (p->phi_start + (double)(jam->k_grid + k + 1) * p->dphi < phi_touch * (1.0 - 1e-12))
            k++;
        if (k == 0)
            return DEM_OK;
        jam->k_grid += k;
        int rc = set_phi(s, &jam->phi, p->phi_start + (double)jam->k_grid * p->dphi);
        if (rc)
            return rc;
        jam->r.n_compressions += k;
        jam->r.n_jumps++;
        if (jam->phi > p->phi_max)
            return DEM_OK;
    }
}

static int in_band(const struct dem_jam_params *p, double pressure)
{
    return fabs(pressure - p->pressure) <= p->pressure_tol * p->pressure;
}

static void drop_before(struct dem_jam *jam)
{
    if (jam->has_before)
        dem_system_release(&jam->before);
    memset(&jam->before, 0, sizeof jam->before);
    jam->has_before = 0;
}

/* At a compression step: the contact-free stretch jumped, the state kept as `before`, the next
 * increment (dphi_coarse far from jamming, dphi near it) applied, its relaxation begun. */
static int compress(struct dem_jam *jam)
{
    struct dem_system *s = &jam->s;
    const struct dem_jam_params *p = &jam->p;
    int rc = dem_observe_n_contacts(s) == 0 ? jump(jam) : DEM_OK;
    if (rc)
        return rc;
    if (jam->phi > p->phi_max) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "the relaxed pressure stays below %g up to phi %.4f: target unreachable",
                 p->pressure, p->phi_max);
        return DEM_EINVAL;
    }
    drop_before(jam);
    if ((rc = dem_system_clone(&jam->before, s)))
        return rc;
    jam->has_before = 1;
    jam->phi_before = jam->phi;
    /* far from jamming, increments of dphi_coarse (a whole number of dphi) */
    const uint64_t coarse = (uint64_t)llround(p->dphi_coarse / p->dphi);
    const int is_coarse = p->phi_start + (double)(jam->k_grid + coarse) * p->dphi <= p->phi_fine;
    jam->k_grid += is_coarse ? coarse : 1;
    rc = set_phi(s, &jam->phi, p->phi_start + (double)jam->k_grid * p->dphi);
    jam->increment = jam->phi - jam->phi_before;
    jam->r.n_compressions++;
    relax_begin(jam, p->force_tol, p->max_relax_steps);
    jam->phase = DEM_JAM_RELAX;
    return rc;
}

/* A trial of the bisection: the midpoint of the bracket, compressed from `before`. */
static int bisect_trial(struct dem_jam *jam)
{
    struct dem_system *s = &jam->s;
    if (jam->n_bisect >= JAM_MAX_BISECTIONS) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "cannot land the pressure within %g%% of %g near phi %.6f (bisected %d times)",
                 100.0 * jam->p.pressure_tol, jam->p.pressure, jam->phi_before, JAM_MAX_BISECTIONS);
        return DEM_EINVAL;
    }
    jam->n_bisect++;
    const double mid = 0.5 * (jam->lo + jam->hi);
    dem_system_release(s);
    int rc = dem_system_clone(s, &jam->before);
    if (rc)
        return rc;
    jam->phi = jam->phi_before;
    rc = set_phi(s, &jam->phi, jam->phi_before + mid);
    jam->r.n_compressions++;
    jam->r.n_bisections++;
    relax_begin(jam, jam->p.force_tol, jam->p.max_relax_steps);
    jam->phase = DEM_JAM_BISECT;
    return rc;
}

/* The pressure is in the band: the state is relaxed once more, to the final tolerance. */
static void final_begin(struct dem_jam *jam)
{
    drop_before(jam);
    relax_begin(jam, jam->p.final_force_tol, 10 * jam->p.max_relax_steps);
    jam->phase = DEM_JAM_FINAL;
}

/* A relaxation ended: where the protocol goes from there. */
static int relaxed(struct dem_jam *jam, int how)
{
    const struct dem_jam_params *p = &jam->p;
    const double pr = how == RELAXED_UNJAMMED ? 0.0 : contact_pressure(&jam->s);
    jam->relaxed_pressure = pr;
    switch (jam->phase) {
    case DEM_JAM_RELAX:
        if (in_band(p, pr)) {
            final_begin(jam);
        } else if (pr > p->pressure) {
            /* the last increment overshot: bisect it, always compressing from before */
            jam->lo = 0.0;
            jam->hi = jam->increment;
            jam->n_bisect = 0;
            return bisect_trial(jam);
        } else {
            jam->phase = DEM_JAM_COMPRESS;
        }
        return DEM_OK;
    case DEM_JAM_BISECT: {
        const double mid = 0.5 * (jam->lo + jam->hi);
        if (in_band(p, pr)) {
            final_begin(jam);
            return DEM_OK;
        }
        if (pr > p->pressure)
            jam->hi = mid;
        else
            jam->lo = mid;
        return bisect_trial(jam);
    }
    default: /* DEM_JAM_FINAL */
        jam->phase = DEM_JAM_DONE;
        return DEM_OK;
    }
}

int dem_jam_start(struct dem_jam *jam, const struct dem_jam_params *p)
{
    memset(jam, 0, sizeof *jam);
    jam->p = *p;
    char msg[256];
    int rc = dem_jam_check(p, msg, sizeof msg);
    if (rc) {
        snprintf(jam->s.errmsg, sizeof jam->s.errmsg, "%s", msg);
        return rc;
    }
    rc = dem_system_init(&jam->s, p->n);
    if (rc)
        return rc;
    jam->s.n_threads = p->threads;
    dem_law_paper(&jam->s.law, p->mu);
    rc = place_random(&jam->s, p);
    if (!rc)
        rc = dem_system_setup(&jam->s, p->skin);
    jam->s.damping = p->relaxation == DEM_JAM_VISCOUS ? p->damping : 0.0;
    jam->phi = dem_observe_packing_fraction(&jam->s);
    jam->phase = DEM_JAM_COMPRESS;
    return rc;
}

int dem_jam_advance(struct dem_jam *jam, uint64_t max_steps)
{
    const uint64_t done = jam->r.n_dem_steps;
    const uint64_t until = max_steps > UINT64_MAX - done ? UINT64_MAX : done + max_steps;
    while (jam->phase != DEM_JAM_DONE) {
        int rc;
        if (jam->phase == DEM_JAM_COMPRESS) {
            if ((rc = compress(jam)))
                return rc;
            continue;
        }
        if (jam->r.n_dem_steps >= until)
            return 0;
        rc = relax_block(jam);
        if (rc > 0)
            rc = relaxed(jam, rc);
        if (rc < 0)
            return rc;
    }
    return 1;
}

int dem_jam_take(struct dem_jam *jam, struct dem_system *s, struct dem_jam_result *r)
{
    if (jam->phase != DEM_JAM_DONE) {
        snprintf(s->errmsg, sizeof s->errmsg, "the jam is not finished");
        return DEM_EINVAL;
    }
    *s = jam->s;
    memset(&jam->s, 0, sizeof jam->s);
    *r = jam->r;
    s->damping = 0.0;
    for (size_t i = 0; i < s->n; i++)
        s->vx[i] = s->vy[i] = s->w[i] = 0.0;
    /* The disks have moved far from where they were placed: the packing is handed out in the
     * engine's order (dem_system_order_key), whose half-list rows are even (3.3 list slots per
     * disk at N = 1000 against 4.0), so every run from it is faster. Done at the end only, the
     * protocol's path and its packing are those of the placement order. */
    int rc = dem_system_reorder(s);
    if (rc)
        return rc;
    for (size_t i = 0; i < s->n; i++) /* a fresh packing numbers its disks 1..n in order */
        s->id[i] = (int64_t)i + 1;
    dem_contact_forces(s, 0);
    r->phi = dem_observe_packing_fraction(s);
    r->pressure = contact_pressure(s);
    dem_observe_stress(s, r->sigma);
    return dem_observe_coordination(s, dem_observe_rattler_min_contacts(jam->p.mu), &r->coord);
}

void dem_jam_release(struct dem_jam *jam)
{
    drop_before(jam);
    if (jam->s.n)
        dem_system_release(&jam->s);
    memset(&jam->s, 0, sizeof jam->s);
}

int dem_jam(const struct dem_jam_params *p, struct dem_system *s, struct dem_jam_result *r)
{
    memset(r, 0, sizeof *r);
    memset(s, 0, sizeof *s);
    struct dem_jam jam;
    int rc = dem_jam_start(&jam, p);
    while (rc == 0)
        rc = dem_jam_advance(&jam, UINT64_MAX);
    if (rc == 1) {
        rc = dem_jam_take(&jam, s, r);
        if (rc && s->n) {
            char keep[sizeof s->errmsg];
            memcpy(keep, s->errmsg, sizeof keep);
            dem_system_release(s);
            memcpy(s->errmsg, keep, sizeof keep);
        }
    } else {
        memcpy(s->errmsg, jam.s.errmsg, sizeof s->errmsg);
    }
    dem_jam_release(&jam);
    return rc;
}
