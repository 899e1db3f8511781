/* shear.c - quasi-static cyclic simple shear at constant pressure (MODEL.md section 5).
 *
 * The jammed L x L packing becomes a cell of width L, height H(t) and tilt gamma(t). Disks
 * whose centres lie within `layer` (4a) of its edges are the boundary: four rigid layers,
 * driven, not integrated. A boundary disk with reference coordinates (X, Y) relative to the
 * cell centre sits at
 *     x = xc + X + gamma Y H / H0,    y = yc + Y H / H0,
 * with the time derivative of that as its velocity and zero spin, so the side layers tilt with
 * gamma and all four follow H. The mobile disks between them feel only contacts.
 *
 * Geometry: the cell is put in the middle of a periodic container three times its size. The
 * boundary layers are dense, so no mobile disk reaches the container's edge and no pair ever
 * sees a periodic image: the hot loop is the periodic kernel unchanged, the geometry is that of
 * a closed cell (dem_shear_escaped() checks it every frame).
 *
 * Strain: gamma = 0 -> Gamma -> 0 -> -Gamma -> 0 is one cycle, at constant |gammadot|. A
 * quarter cycle is n_q = round(Gamma / (I sqrt(P) dt)) steps and the strain after k steps of a
 * cycle is an integer multiple of dgamma = Gamma / n_q, so gamma is exactly 0 at the start,
 * middle and end of every cycle and the strain path is a pure function of the step counter.
 * The rate differs from I sqrt(P) by less than 1/(2 n_q) relative (n_q = 81,695 at the paper's
 * Gamma = 0.05).
 *
 * Pressure of the mobile disks: the Love-Weber contact stress of the disks that are
 * integrated, each contact's F (x) del shared half and half between its two disks:
 *     sigma = (W_all - W_driven / 2) / A_m,
 * W_all the sum over every computed contact (mobile-mobile and mobile-boundary, boundary pairs
 * are never computed), W_driven the part from mobile-boundary contacts, and A_m = f_m L H the
 * share of the cell the mobile disks fill, f_m their disk area over the disk area of all. In a
 * uniform packing this is the cell's stress; dividing by L H instead would count the rigid
 * layers' area with no stress in it (about 10% of the cell at N = 5000, 40% at N = 256).
 *
 * The barostat (proportional-integral on the strain rate of the cell):
 *     dH/dt = H (e + (1 / tau_i) int e dt),   e = (P_m - P) / (B_ref tau_p),  B_ref = k_n / 2,
 * explicit in time (H advances with the rate set after the previous force evaluation).
 * Proportional part: an error Delta P moves the walls at the strain rate that would remove it in
 * tau_p if the packing answered affinely with the bulk modulus B_ref (the affine estimate
 * sum_c k_n l_c^2 / (4 A) for these packings: Z about 4, l_c about 2.4 a, phi about 0.84: 0.52
 * k_n). Integral part, tau_i = 4 tau_p: while the packing compacts or dilates at a steady rate
 * the integral carries that rate, so that P_m is not held off the target to drive it.
 *
 * Its response time (docs/shear.md has the measurements behind it): the pressure must hold
 * within +-10% at every step of a cycle and +-3% at the frames (MODEL.md 5). Under shear the
 * packing dilates and contracts at a strain rate beta gammadot (beta, the dilatancy, measured
 * at about 0.25), and a proportional law lags by Delta P / P = (B / P) beta gammadot tau_p: the
 * error is set by the strain the cell shears through in tau_p, not by the time. So
 *     tau_p = kappa_p / gammadot,   kappa_p = 5e-4 (BAROSTAT_STRAIN),
 * clamped to [t_col, t_ac]: the walls never answer faster than a collision (t_col, 4.03, so that
 * they do not follow single contacts' oscillations) and never slower than sound crosses the cell
 * (t_ac = L / sqrt(k_n / rho)). Faster than t_ac is stable because P_m includes the
 * mobile-boundary contacts, which feel a wall at once: the loop has no acoustic delay at high
 * frequency. At the paper's scale (N = 5000, I = 2e-4) tau_p = 39.5 (t_ac = 166); at I = 2e-3,
 * t_col. (Until 0.3.0 the default was sqrt(t_ac t_cycle), 150-1600: at N = 1000, I = 2e-3 the
 * pressure swung by -22% / +33% inside a cycle at Gamma = 0.05 and -55% / +60% at Gamma = 0.2;
 * now within -2.1% / +2.0%, docs/shear.md.)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "contract.h"
#include "dem_protocol.h"

#define BAROSTAT_B_REF 0.5    /* x k_n, see above */
#define BAROSTAT_INTEGRAL 4.0 /* tau_i / tau_p, see above */
#define BAROSTAT_STRAIN 5e-4  /* kappa_p: the strain the cell shears through in tau_p */

double dem_shear_barostat_time(double gammadot, double t_col, double t_acoustic)
{
    const double t = BAROSTAT_STRAIN / gammadot;
    return t < t_col ? t_col : t > t_acoustic ? t_acoustic : t;
}

void dem_shear_defaults(struct dem_shear_params *p)
{
    *p = (struct dem_shear_params){
        .gamma_amp = 0.05, .pressure = 4e-3, .inertial = 2e-4, .layer = 4.0, .barostat_time = 0.0};
}

int dem_shear_check(const struct dem_shear_params *p, char *errmsg, size_t size)
{
    const char *bad = NULL;
    double v = 0.0;
    if (!(p->gamma_amp > 0.0 && p->gamma_amp <= 1.0))
        bad = "strain amplitude Gamma must be in (0, 1]", v = p->gamma_amp;
    else if (!(p->pressure > 0.0 && isfinite(p->pressure)))
        bad = "pressure must be > 0", v = p->pressure;
    else if (!(p->inertial > 0.0 && p->inertial <= 1.0))
        bad = "inertial number must be in (0, 1]", v = p->inertial;
    else if (!(p->layer > 0.0 && isfinite(p->layer)))
        bad = "boundary layer thickness must be > 0", v = p->layer;
    else if (!(p->barostat_time >= 0.0 && isfinite(p->barostat_time)))
        bad = "barostat time must be >= 0 (0: automatic)", v = p->barostat_time;
    if (bad) {
        snprintf(errmsg, size, "%s, got %g", bad, v);
        return DEM_EINVAL;
    }
    return DEM_OK;
}

void dem_shear_release(struct dem_shear *sh)
{
    free(sh->boundary);
    free(sh->bx0);
    free(sh->bY);
    free(sh->band_cycle.hist);
    free(sh->band_all.hist);
    sh->boundary = NULL;
    sh->bx0 = sh->bY = NULL;
    sh->band_cycle.hist = sh->band_all.hist = NULL;
}

/* ---- the pressure band ---------------------------------------------------------------- */

static void band_reset(struct dem_shear_band *b)
{
    b->min = INFINITY;
    b->max = -INFINITY;
    b->sum = 0.0;
    b->n = 0;
    memset(b->hist, 0, DEM_SHEAR_BAND_BINS * sizeof *b->hist);
}

static void band_add(struct dem_shear_band *b, double p, double p_target)
{
    const double u = floor(p / (p_target * DEM_SHEAR_BAND_WIDTH));
    const size_t k = !(u >= 0.0)                ? 0
                     : u >= DEM_SHEAR_BAND_BINS ? DEM_SHEAR_BAND_BINS - 1
                                                : (size_t)u;
    b->hist[k]++;
    b->min = p < b->min ? p : b->min;
    b->max = p > b->max ? p : b->max;
    b->sum += p;
    b->n++;
}

double dem_shear_band_quantile(const struct dem_shear_band *b, double q, double p_target)
{
    if (!b->n || !b->hist)
        return NAN;
    const double want = q * (double)b->n;
    double below = 0.0, v = b->max;
    for (size_t k = 0; k < DEM_SHEAR_BAND_BINS; k++) {
        const double c = (double)b->hist[k];
        if (c > 0.0 && below + c >= want) {
            v = ((double)k + (want - below) / c) * DEM_SHEAR_BAND_WIDTH * p_target;
            break;
        }
        below += c;
    }
    return v < b->min ? b->min : v > b->max ? b->max : v;
}

int dem_shear_alloc_bands(struct dem_shear *sh)
{
    sh->band_cycle.hist = malloc(DEM_SHEAR_BAND_BINS * sizeof *sh->band_cycle.hist);
    sh->band_all.hist = malloc(DEM_SHEAR_BAND_BINS * sizeof *sh->band_all.hist);
    if (!sh->band_cycle.hist || !sh->band_all.hist)
        return DEM_ENOMEM;
    band_reset(&sh->band_cycle);
    band_reset(&sh->band_all);
    return DEM_OK;
}

/* After the step that completed a cycle: its band and its frame's pressure. */
static void band_cycle_end(struct dem_shear *sh)
{
    const double P = sh->p.pressure, pm = sh->p_mobile;
    const struct dem_shear_band *c = &sh->band_cycle;
    sh->n_cycles++;
    sh->n_cycles_within +=
        c->min >= (1.0 - DEM_SHEAR_CYCLE_TOL) * P && c->max <= (1.0 + DEM_SHEAR_CYCLE_TOL) * P;
    sh->frame_p_min = sh->n_frames && sh->frame_p_min < pm ? sh->frame_p_min : pm;
    sh->frame_p_max = sh->n_frames && sh->frame_p_max > pm ? sh->frame_p_max : pm;
    sh->frame_p_sum += pm;
    sh->n_frames++;
    sh->n_frames_within += fabs(pm - P) <= DEM_SHEAR_FRAME_TOL * P;
}

static double wrap_into(double x, double lo, double l)
{
    double u = fmod(x - lo, l);
    if (u < 0.0)
        u += l;
    return lo + u;
}

int dem_shear_prepare(struct dem_shear *sh, struct dem_system *s, const struct dem_shear_params *p)
{
    memset(sh, 0, sizeof *sh);
    int rc = dem_shear_check(p, s->errmsg, sizeof s->errmsg);
    if (rc)
        return rc;
    rc = dem_law_check(&s->law);
    if (rc) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid contact law");
        return rc;
    }
    sh->p = *p;
    const size_t n = s->n;
    const struct dem_box b = s->box;
    sh->L = b.lx;
    sh->H0 = b.ly;
    sh->xc = b.xlo + 0.5 * b.lx;
    sh->yc = b.ylo + 0.5 * b.ly;
    double rmax = 0.0, area = 0.0, area_mobile = 0.0;
    size_t nb = 0;
    for (size_t i = 0; i < n; i++) {
        s->x[i] = wrap_into(s->x[i], b.xlo, b.lx);
        s->y[i] = wrap_into(s->y[i], b.ylo, b.ly);
        s->ix[i] = s->iy[i] = 0;
        const double X = s->x[i] - sh->xc, Y = s->y[i] - sh->yc;
        const int edge = X < -0.5 * sh->L + p->layer || X > 0.5 * sh->L - p->layer ||
                         Y < -0.5 * sh->H0 + p->layer || Y > 0.5 * sh->H0 - p->layer;
        s->is_driven[i] = (uint8_t)edge;
        nb += (size_t)edge;
        const double a = DEM_PI * s->r[i] * s->r[i];
        area += a;
        if (!edge)
            area_mobile += a;
        if (s->r[i] > rmax)
            rmax = s->r[i];
    }
    /* the mobile region must hold a few disks across: L - 2 layer >= 4 r_max */
    const double need = 2.0 * p->layer + 4.0 * rmax;
    if (sh->L < need || sh->H0 < need || nb == n || n - nb < 2) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "%zu disks make a %.4g x %.4g cell: too small for boundary layers of %g "
                 "(each side must exceed %.4g; about %.0f disks are needed)",
                 n, sh->L, sh->H0, p->layer, need,
                 ceil((double)n * (need * need) / (sh->L * sh->H0)));
        return DEM_EINVAL;
    }
    sh->n_boundary = nb;
    sh->boundary = malloc((nb + 1) * sizeof *sh->boundary);
    sh->bx0 = malloc((nb + 1) * sizeof *sh->bx0);
    sh->bY = malloc((nb + 1) * sizeof *sh->bY);
    if (!sh->boundary || !sh->bx0 || !sh->bY || dem_shear_alloc_bands(sh)) {
        dem_shear_release(sh);
        snprintf(s->errmsg, sizeof s->errmsg, "out of memory");
        return DEM_ENOMEM;
    }
    for (size_t i = 0, k = 0; i < n; i++)
        if (s->is_driven[i]) {
            sh->boundary[k] = (uint32_t)i;
            sh->bx0[k] = s->x[i];
            sh->bY[k] = s->y[i] - sh->yc;
            s->vx[i] = s->vy[i] = s->w[i] = 0.0;
            k++;
        }
    sh->disk_area = area;
    sh->mobile_area_fraction = area_mobile / area;

    /* the container: three times the cell, centred on it */
    const double side = 3.0 * (sh->L > sh->H0 ? sh->L : sh->H0);
    s->box = (struct dem_box){sh->xc - 0.5 * side, sh->yc - 0.5 * side, side, side};

    const double dt = s->law.dt;
    /* the contract's formula, so that demq sweep --dry-run counts the steps the engine runs */
    const uint64_t n_quarter = demq_shear_quarter_steps(p->gamma_amp, p->inertial, p->pressure, dt);
    if (!n_quarter) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "a quarter cycle of more than 1e15 steps is too long");
        dem_shear_release(sh);
        return DEM_EINVAL;
    }
    const double nq = (double)n_quarter;
    sh->n_quarter = n_quarter;
    sh->dgamma = p->gamma_amp / nq;
    sh->t_acoustic = sh->L / sqrt(s->law.kn);
    sh->t_cycle = 4.0 * nq * dt;
    const double rate = p->inertial * sqrt(p->pressure); /* the shear rate gammadot */
    sh->tau_p = p->barostat_time > 0.0
                    ? p->barostat_time
                    : dem_shear_barostat_time(rate, dt / DEM_DT_FRACTION, sh->t_acoustic);
    sh->H = sh->H0;
    sh->hdot = 0.0;
    sh->hrate_integral = 0.0;
    sh->cycle = 0;
    sh->k = 0;
    sh->gamma = 0.0;
    return DEM_OK;
}

double dem_shear_gamma_at(const struct dem_shear *sh, uint64_t k)
{
    const int64_t q = (int64_t)sh->n_quarter, kk = (int64_t)k;
    const int64_t m = kk <= q ? kk : (kk <= 3 * q ? 2 * q - kk : kk - 4 * q);
    return (double)m * sh->dgamma;
}

double dem_shear_phi(const struct dem_shear *sh)
{
    return sh->disk_area / (sh->L * sh->H);
}

/* Stress of the mobile disks from the last force evaluation, and the barostat's next rate;
 * dt > 0 advances the barostat's integral term by one step. */
static void measure(struct dem_shear *sh, const struct dem_system *s, double dt)
{
    const double am = sh->mobile_area_fraction * sh->L * sh->H;
    const double wxx = s->virial[0] - 0.5 * s->virial_driven[0];
    const double wxy = s->virial[1] - 0.5 * s->virial_driven[1];
    const double wyx = s->virial[2] - 0.5 * s->virial_driven[2];
    const double wyy = s->virial[3] - 0.5 * s->virial_driven[3];
    sh->p_mobile = 0.5 * (wxx + wyy) / am;
    sh->sxy_mobile = 0.5 * (wxy + wyx) / am; /* symmetric part, as jam reports */
    const double e =
        (sh->p_mobile - sh->p.pressure) / (BAROSTAT_B_REF * s->law.kn * sh->tau_p); /* 1/time */
    sh->hrate_integral += e * dt / (BAROSTAT_INTEGRAL * sh->tau_p);
    sh->hdot = sh->H * (e + sh->hrate_integral);
}

int dem_shear_start(struct dem_shear *sh, struct dem_system *s)
{
    if (!s->is_setup) {
        snprintf(s->errmsg, sizeof s->errmsg, "dem_shear_start: system not set up");
        return DEM_EINVAL;
    }
    sh->gamma = dem_shear_gamma_at(sh, sh->k);
    measure(sh, s, 0.0);
    return DEM_OK;
}

/* Boundary disks at strain gamma and height H, moving with rates gdot and hdot. */
static void drive(const struct dem_shear *sh, struct dem_system *s, double gamma, double gdot)
{
    const double h = sh->H / sh->H0, hd = sh->hdot / sh->H0, yc = sh->yc;
    const uint32_t *restrict idx = sh->boundary;
    const double *restrict bx0 = sh->bx0, *restrict bY = sh->bY;
    double *restrict x = s->x, *restrict y = s->y, *restrict vx = s->vx, *restrict vy = s->vy;
    double *restrict w = s->w;
    for (size_t b = 0; b < sh->n_boundary; b++) {
        const uint32_t i = idx[b];
        const double yh = bY[b] * h;
        y[i] = yc + yh;
        x[i] = bx0[b] + gamma * yh;
        vx[i] = gdot * yh + gamma * bY[b] * hd;
        vy[i] = bY[b] * hd;
        w[i] = 0.0;
    }
}

int dem_shear_step(struct dem_shear *sh, struct dem_system *s)
{
    const double dt = s->law.dt;
    const uint64_t q = sh->n_quarter, k1 = sh->k + 1;
    const double sign = k1 <= q ? 1.0 : (k1 <= 3 * q ? -1.0 : 1.0);
    const double gamma = dem_shear_gamma_at(sh, k1);

    if (sh->k == 0)
        band_reset(&sh->band_cycle); /* a new cycle */
    dem_integrate_first(s);
    sh->H += dt * sh->hdot;
    drive(sh, s, gamma, sign * sh->dgamma / dt);
    int rc = dem_system_forces(s, 1);
    if (rc)
        return rc;
    dem_integrate_second(s);
    s->step++;

    int completed = 0;
    if (k1 == 4 * q) {
        sh->k = 0;
        sh->cycle++;
        completed = 1;
    } else {
        sh->k = k1;
    }
    sh->gamma = gamma;
    measure(sh, s, dt);
    band_add(&sh->band_cycle, sh->p_mobile, sh->p.pressure);
    band_add(&sh->band_all, sh->p_mobile, sh->p.pressure);
    if (completed)
        band_cycle_end(sh);
    if (!isfinite(sh->H) || !(sh->H > 0.0)) {
        snprintf(s->errmsg, sizeof s->errmsg, "the barostat lost the cell (H = %g at step %llu)",
                 sh->H, (unsigned long long)s->step);
        return DEM_EINVAL;
    }
    return completed;
}

int dem_shear_coordination(const struct dem_shear *sh, const struct dem_system *s,
                           struct dem_coordination *out)
{
    (void)sh;
    return dem_observe_coordination_fixed(s, dem_observe_rattler_min_contacts(s->law.mu),
                                          s->is_driven, out);
}

/* Index of a mobile disk that left the cell (reduced coordinates outside it, or wrapped by
 * the container), or -1. */
int dem_shear_escaped(const struct dem_shear *sh, const struct dem_system *s)
{
    const double h = sh->H / sh->H0;
    for (size_t i = 0; i < s->n; i++) {
        if (s->is_driven[i])
            continue;
        const double v = (s->y[i] - sh->yc) / h;
        const double u = s->x[i] - sh->xc - sh->gamma * (s->y[i] - sh->yc);
        if (s->ix[i] || s->iy[i] || fabs(u) > 0.5 * sh->L || fabs(v) > 0.5 * sh->H0)
            return (int)i;
    }
    return -1;
}
