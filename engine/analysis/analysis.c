/* analysis.c - the observables of MODEL.md section 6 from a stroboscopic trajectory, streamed
 * frame by frame (definitions and choices in docs/analysis.md, output in schema/analysis.md).
 *
 * Memory is bounded by what the definitions need, never by the length of the run: a ring of
 * the last 2 t_f frames (the coarse-grained displacement of cycle t needs frames t - t_f + 1 ..
 * t + t_f, and the one-cycle displacements need the last three), the frames kept as MSD
 * origins (a log-spaced set plus one every msd_every cycles), a few numbers per cycle and the
 * histograms. Mobile disks only (boundary == 0); boundary disks enter only as contact partners
 * (D2min) and as the outer cells of the Voronoi tessellation.
 *
 * Invariant of the stream: frame t arrives after frames 0 .. t - 1, and at that moment
 * everything that needs no frame beyond t is computed: one-cycle quantities of cycle t - 1
 * (dx(t_w, 1) = x(t_w + 1) - x(t_w)), M of cycle t - 2, the coarse-grained displacement of
 * cycle t - t_f, MSDs ending at t, the Voronoi cells of t.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem_analysis.h"
#include "dem_h5.h"

#define AN_FORMAT "demq-analysis"
#define AN_VERSION 1

void dem_analysis_defaults(struct dem_analysis_opts *o)
{
    *o = (struct dem_analysis_opts){.t_f = 15,
                                    .top_fraction = 0.05,
                                    .cluster_window = 100,
                                    .msd_every = 100,
                                    .voronoi_every = 100,
                                    .transient = 20.0,
                                    .gs_width = 0.1,
                                    .gs_bins = 200,
                                    .map_bins = 40,
                                    .phi_lo = 0.5,
                                    .phi_width = 0.005,
                                    .phi_bins = 120};
}

static int an_fail(struct dem_analysis *a, int code, const char *what)
{
    snprintf(a->errmsg, sizeof a->errmsg, "%s", what);
    return code;
}

static void *zalloc(size_t count, size_t size)
{
    return calloc(count ? count : 1, size);
}

void dem_analysis_release(struct dem_analysis *a)
{
    double **d[] = {
        &a->radius,      &a->phi,         &a->dx2,         &a->m,          &a->m_xy,
        &a->alpha2,      &a->p_dx_gt3,    &a->dr2_cg,      &a->cluster,    &a->z,
        &a->pressure,    &a->map,         &a->ring,        &a->dx,         &a->dy,
        &a->dxp,         &a->dyp,         &a->zero,        &a->cgx,        &a->cgy,
        &a->cg2,         &a->origin_pos,  &a->msd,         &a->vor_mean,   &a->vor_global,
        &a->vor_hist,    &a->px,          &a->py,          &a->dx2_s15,    &a->dx2_s50,
        &a->m_s15,       &a->m_s50,       &a->m_fig2d,     &a->win_level,  &a->msd_stationary,
        &a->p_cycle_min, &a->p_cycle_p05, &a->p_cycle_p95, &a->p_cycle_max};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++) {
        free(*d[k]);
        *d[k] = NULL;
    }
    free(a->is_mobile);
    free(a->is_rattler);
    free(a->nr_mask);
    free(a->rat_x);
    dem_vanhove_release(&a->gs_nr);
    free(a->label);
    free(a->origin);
    free(a->lag);
    free(a->lag_index);
    free(a->origin_slot);
    free(a->vor_frame);
    free(a->win_start);
    free(a->win_cycles);
    free(a->msd_n_stationary);
    a->win_start = a->win_cycles = a->msd_n_stationary = NULL;
    a->is_mobile = a->label = NULL;
    a->origin = a->lag = a->vor_frame = NULL;
    a->lag_index = a->origin_slot = NULL;
    for (size_t k = 0; k < a->n_hires; k++) {
        free(a->hires[k].gamma);
        free(a->hires[k].d2min);
        free(a->hires[k].d2min_fl);
    }
    free(a->hires);
    a->hires = NULL;
    a->n_hires = 0;
    dem_vanhove_release(&a->gs);
}

/* Inserts v into the ascending set s of *m values unless it is there. */
static void add_unique(uint64_t *s, size_t *m, uint64_t v)
{
    for (size_t k = 0; k < *m; k++)
        if (s[k] == v)
            return;
    size_t k = (*m)++;
    while (k > 0 && s[k - 1] > v) {
        s[k] = s[k - 1];
        k--;
    }
    s[k] = v;
}

/* MSD origins: 0, 1, round(10^(k/5)) and every msd_every cycles, below the last frame; lags:
 * round(10^(k/10)) up to the last frame. */
static int msd_plan(struct dem_analysis *a)
{
    const uint64_t T = a->n_frames;
    a->origin = zalloc(T + 64, sizeof *a->origin);
    a->lag = zalloc(T + 64, sizeof *a->lag);
    a->lag_index = zalloc(T + 1, sizeof *a->lag_index);
    a->origin_slot = zalloc(T + 1, sizeof *a->origin_slot);
    if (!a->origin || !a->lag || !a->lag_index || !a->origin_slot)
        return DEM_ENOMEM;
    for (uint64_t t = 0; t <= T; t++)
        a->lag_index[t] = a->origin_slot[t] = -1;
    if (T < 2)
        return DEM_OK;
    add_unique(a->origin, &a->n_origins, 0);
    for (int k = 0;; k++) {
        const uint64_t v = (uint64_t)llround(pow(10.0, k / 5.0));
        if (v >= T - 1)
            break;
        add_unique(a->origin, &a->n_origins, v);
    }
    for (uint64_t v = a->o.msd_every; a->o.msd_every && v < T - 1; v += a->o.msd_every)
        add_unique(a->origin, &a->n_origins, v);
    for (int k = 0;; k++) {
        const uint64_t v = (uint64_t)llround(pow(10.0, k / 10.0));
        if (v > T - 1)
            break;
        add_unique(a->lag, &a->n_lags, v);
    }
    for (size_t k = 0; k < a->n_lags; k++)
        a->lag_index[a->lag[k]] = (int32_t)k;
    for (size_t k = 0; k < a->n_origins; k++)
        a->origin_slot[a->origin[k]] = (int32_t)k;
    a->origin_pos = zalloc(a->n_origins * 2 * a->n_mobile, sizeof *a->origin_pos);
    a->msd = zalloc(a->n_origins * a->n_lags, sizeof *a->msd);
    if (!a->origin_pos || !a->msd)
        return DEM_ENOMEM;
    for (size_t k = 0; k < a->n_origins * a->n_lags; k++)
        a->msd[k] = NAN;
    return DEM_OK;
}

/* Voronoi frames: 0, every voronoi_every cycles, and the last. */
static int voronoi_plan(struct dem_analysis *a)
{
    const uint64_t T = a->n_frames, every = a->o.voronoi_every;
    a->vor_frame = zalloc(T / (every ? every : T) + 3, sizeof *a->vor_frame);
    if (!a->vor_frame)
        return DEM_ENOMEM;
    for (uint64_t t = 0; every && t < T; t += every)
        add_unique(a->vor_frame, &a->n_vor, t);
    add_unique(a->vor_frame, &a->n_vor, 0);
    add_unique(a->vor_frame, &a->n_vor, T - 1);
    a->vor_mean = zalloc(a->n_vor, sizeof *a->vor_mean);
    a->vor_global = zalloc(a->n_vor, sizeof *a->vor_global);
    a->vor_hist = zalloc(a->n_vor * (a->o.phi_bins + 2), sizeof *a->vor_hist);
    a->px = zalloc(a->n, sizeof *a->px);
    a->py = zalloc(a->n, sizeof *a->py);
    if (!a->vor_mean || !a->vor_global || !a->vor_hist || !a->px || !a->py)
        return DEM_ENOMEM;
    return DEM_OK;
}

static int check_opts(const struct dem_analysis_opts *o)
{
    return o->t_f >= 1 && o->t_f <= 1000 && o->top_fraction > 0.0 && o->top_fraction <= 1.0 &&
           o->cluster_window >= 1 && o->transient >= 0.0 && o->gs_width > 0.0 && o->gs_bins >= 1 &&
           o->map_bins >= 1 && o->phi_width > 0.0 && o->phi_bins >= 1;
}

/* Per-cycle series, NaN until computed. */
static int alloc_series(struct dem_analysis *a)
{
    const size_t T = (size_t)a->n_frames, n = a->n;
    double **s[] = {&a->phi,         &a->dx2,         &a->m,           &a->m_xy,       &a->alpha2,
                    &a->p_dx_gt3,    &a->dr2_cg,      &a->cluster,     &a->z,          &a->pressure,
                    &a->p_cycle_min, &a->p_cycle_p05, &a->p_cycle_p95, &a->p_cycle_max};
    for (size_t k = 0; k < sizeof s / sizeof s[0]; k++) {
        *s[k] = zalloc(T, sizeof(double));
        if (!*s[k])
            return DEM_ENOMEM;
        for (size_t t = 0; t < T; t++)
            (*s[k])[t] = NAN;
    }
    a->map = zalloc(T * a->o.map_bins, sizeof *a->map);
    a->ring_len = (size_t)(2 * a->o.t_f > 3 ? 2 * a->o.t_f : 3);
    a->ring = zalloc(a->ring_len * 2 * n, sizeof *a->ring);
    double **w[] = {&a->dx, &a->dy, &a->dxp, &a->dyp, &a->zero, &a->cgx, &a->cgy, &a->cg2};
    for (size_t k = 0; k < sizeof w / sizeof w[0]; k++)
        if (!(*w[k] = zalloc(n, sizeof(double))))
            return DEM_ENOMEM;
    a->label = zalloc(n, 1);
    if (!a->map || !a->ring || !a->label)
        return DEM_ENOMEM;
    for (size_t k = 0; k < T * a->o.map_bins; k++)
        a->map[k] = NAN;
    return DEM_OK;
}

int dem_analysis_init(struct dem_analysis *a, const struct dem_analysis_opts *o, size_t n,
                      const double *radius, const uint8_t *boundary, uint64_t n_frames,
                      double gamma_amp, double L, double xc)
{
    memset(a, 0, sizeof *a);
    a->o = *o;
    if (!check_opts(o))
        return an_fail(a, DEM_EINVAL, "invalid analysis settings");
    if (n == 0 || n_frames == 0 || !(gamma_amp > 0.0) || !(L > 0.0) || !isfinite(xc))
        return an_fail(a, DEM_EINVAL, "empty trajectory or invalid cell parameters");
    a->n = n;
    a->n_frames = n_frames;
    a->gamma_amp = gamma_amp;
    a->L = L;
    a->xc = xc;
    a->radius = malloc(n * sizeof *a->radius);
    a->is_mobile = malloc(n);
    int rc = a->radius && a->is_mobile ? DEM_OK : DEM_ENOMEM;
    if (!rc) {
        memcpy(a->radius, radius, n * sizeof *a->radius);
        for (size_t i = 0; i < n; i++) {
            a->is_mobile[i] = !boundary[i];
            a->n_mobile += !boundary[i];
        }
        if (a->n_mobile == 0)
            rc = an_fail(a, DEM_EINVAL, "no mobile disk in the trajectory");
    }
    if (!rc)
        rc = alloc_series(a);
    if (!rc)
        rc = msd_plan(a);
    if (!rc)
        rc = voronoi_plan(a);
    if (!rc)
        rc = dem_vanhove_init(&a->gs, o->gs_bins, o->gs_width);
    if (!rc)
        rc = dem_vanhove_init(&a->gs_nr, o->gs_bins, o->gs_width);
    a->mu = NAN;
    a->ml.xi = a->ml.xi_err = a->ml_nr.xi = a->ml_nr.xi_err = NAN;
    if (!rc) {
        a->is_rattler = zalloc(n, 1);
        a->nr_mask = zalloc(n, 1);
        a->rat_x = zalloc(2 * n, sizeof *a->rat_x);
        rc = a->is_rattler && a->nr_mask && a->rat_x ? DEM_OK : DEM_ENOMEM;
    }
    if (rc) {
        if (rc == DEM_ENOMEM)
            an_fail(a, rc, "out of memory for the analysis");
        dem_analysis_release(a);
    }
    return rc;
}

static const double *frame_at(const struct dem_analysis *a, uint64_t t)
{
    return a->ring + (size_t)(t % a->ring_len) * 2 * a->n;
}

/* The rattlers of frame pos (MODEL.md 4, as the run's Z: mobile disks with fewer than 2
 * contacts, 3 at mu = 0 or mu unknown, removed until none is left; contacts with boundary disks
 * count; a contact is an overlap r_ij < R_i + R_j), into a->is_rattler. */
static int rattlers(struct dem_analysis *a, const double *pos)
{
    const size_t n = a->n;
    double *x = a->rat_x, *y = a->rat_x + n;
    for (size_t i = 0; i < n; i++) {
        x[i] = pos[2 * i];
        y[i] = pos[2 * i + 1];
    }
    struct dem_pairs c;
    int rc = dem_cluster_contacts(n, x, y, a->radius, &c);
    if (rc == DEM_EINVAL) { /* a set too sparse to bin: no contacts, every mobile disk rattles */
        memcpy(a->is_rattler, a->is_mobile, n);
        return DEM_OK;
    }
    uint32_t *count = rc ? NULL : calloc(n, sizeof *count);
    if (!rc && !count)
        rc = DEM_ENOMEM;
    if (!rc) {
        const uint32_t need = a->mu > 0.0 ? 2 : 3;
        memset(a->is_rattler, 0, n);
        /* count the contacts among the disks kept, mark those with too few, until none goes */
        for (int changed = 1; changed;) {
            changed = 0;
            memset(count, 0, n * sizeof *count);
            for (size_t k = 0; k < c.n; k++)
                if (!a->is_rattler[c.i[k]] && !a->is_rattler[c.j[k]]) {
                    count[c.i[k]]++;
                    count[c.j[k]]++;
                }
            for (size_t i = 0; i < n; i++)
                if (a->is_mobile[i] && !a->is_rattler[i] && count[i] < need) {
                    a->is_rattler[i] = 1;
                    changed = 1;
                }
        }
    }
    free(count);
    dem_cluster_pairs_release(&c);
    return rc;
}

/* G_s without the rattlers of the cycle's first frame (a->is_rattler), each cycle scaled by
 * the rms of the disks kept; and how many of the d_x > 3 values are rattlers'. */
static int vanhove_no_rattlers(struct dem_analysis *a, double dx2)
{
    double sum = 0.0;
    size_t kept = 0, n_rat = 0;
    const double cut = 3.0 * sqrt(dx2);
    for (size_t i = 0; i < a->n; i++) {
        a->nr_mask[i] = a->is_mobile[i] && !a->is_rattler[i];
        if (a->nr_mask[i]) {
            sum += a->dx[i] * a->dx[i];
            kept++;
        }
        if (a->is_mobile[i] && fabs(a->dx[i]) > cut) {
            a->tail_n += 1.0;
            a->tail_n_rattler += a->is_rattler[i];
        }
        n_rat += a->is_mobile[i] && a->is_rattler[i];
    }
    a->rattler_sum += (double)n_rat / (double)a->n_mobile;
    if (!kept || !(sum > 0.0))
        return DEM_OK;
    return dem_vanhove_add(&a->gs_nr, a->n, a->dx, sqrt(sum / (double)kept), a->nr_mask);
}

/* One-cycle displacements of cycle t_w = t - 1: dx2 (summed in index order, as the run does,
 * so that it equals the file's /observables/dx2 of frame t bit for bit), alpha_2, P(d_x > 3),
 * G_s after the transient, and M(t_w) with the previous cycle's displacements. */
static int one_cycle(struct dem_analysis *a, uint64_t t)
{
    const double *p1 = frame_at(a, t), *p0 = frame_at(a, t - 1);
    const uint64_t tw = t - 1;
    double sum = 0.0;
    size_t count = 0;
    for (size_t i = 0; i < a->n; i++) {
        a->dxp[i] = a->dx[i];
        a->dyp[i] = a->dy[i];
        a->dx[i] = p1[2 * i] - p0[2 * i];
        a->dy[i] = p1[2 * i + 1] - p0[2 * i + 1];
        if (a->is_mobile[i]) {
            sum += a->dx[i] * a->dx[i];
            count++;
        }
    }
    const double dx2 = sum / (double)count;
    a->dx2[tw] = dx2;
    double v;
    if (!dem_stats_alpha2(a->n, a->dx, a->dy, a->is_mobile, &v))
        a->alpha2[tw] = v;
    if (dx2 > 0.0) {
        const double cut = 3.0 * sqrt(dx2);
        size_t over = 0;
        for (size_t i = 0; i < a->n; i++)
            over += a->is_mobile[i] && fabs(a->dx[i]) > cut;
        a->p_dx_gt3[tw] = (double)over / (double)count;
        if ((double)tw * a->gamma_amp >= a->o.transient) {
            int rc = dem_vanhove_add(&a->gs, a->n, a->dx, sqrt(dx2), a->is_mobile);
            if (!rc)
                rc = vanhove_no_rattlers(a, dx2);
            if (rc)
                return rc;
            if (a->gs_cycles++ == 0)
                a->gs_first = tw;
            a->gs_last = tw;
        }
    }
    if (tw >= 1) {
        if (!dem_stats_memory(a->n, a->dxp, a->zero, a->dx, a->zero, a->is_mobile, &v))
            a->m[tw] = v;
        if (!dem_stats_memory(a->n, a->dxp, a->dyp, a->dx, a->dy, a->is_mobile, &v))
            a->m_xy[tw] = v;
    }
    return DEM_OK;
}

/* Coarse-grained displacement of cycle tc = t - t_f (frames tc - t_f + 1 .. t are in the
 * ring), its mobile mean, the clustering level of its top fraction and the map along x. */
static int coarse_grained(struct dem_analysis *a, uint64_t t)
{
    const uint64_t tf = a->o.t_f, tc = t - tf;
    const size_t n = a->n;
    for (size_t i = 0; i < n; i++)
        a->cgx[i] = a->cgy[i] = 0.0;
    for (uint64_t s = tc + 1 - tf; s <= t; s++) {
        const double *p = frame_at(a, s);
        const double sign = s <= tc ? 1.0 : -1.0;
        for (size_t i = 0; i < n; i++) {
            a->cgx[i] += sign * p[2 * i];
            a->cgy[i] += sign * p[2 * i + 1];
        }
    }
    double sum = 0.0;
    for (size_t i = 0; i < n; i++) {
        const double ux = a->cgx[i] / (double)tf, uy = a->cgy[i] / (double)tf;
        a->cg2[i] = ux * ux + uy * uy;
        if (a->is_mobile[i])
            sum += a->cg2[i];
    }
    a->dr2_cg[tc] = sum / (double)a->n_mobile;
    /* the frame's own positions: contacts and bins */
    const double *p = frame_at(a, tc);
    for (size_t i = 0; i < n; i++) {
        a->px[i] = p[2 * i];
        a->py[i] = p[2 * i + 1];
    }
    size_t n_lab;
    double level;
    int rc = dem_cluster_top(n, a->cg2, a->is_mobile, a->o.top_fraction, a->label, &n_lab);
    if (!rc)
        rc = dem_cluster_level(n, a->px, a->py, a->radius, NULL, a->label, &level, NULL);
    if (rc)
        return rc;
    a->cluster[tc] = level;
    const size_t nb = a->o.map_bins;
    double *row = a->map + (size_t)tc * nb;
    size_t *cnt = zalloc(nb, sizeof *cnt);
    if (!cnt)
        return DEM_ENOMEM;
    for (size_t b = 0; b < nb; b++)
        row[b] = 0.0;
    const double x0 = a->xc - 0.5 * a->L;
    for (size_t i = 0; i < n; i++) {
        if (!a->is_mobile[i])
            continue;
        double u = floor((a->px[i] - x0) / a->L * (double)nb);
        size_t b = u < 0.0 ? 0 : u >= (double)nb ? nb - 1 : (size_t)u;
        row[b] += a->cg2[i];
        cnt[b]++;
    }
    for (size_t b = 0; b < nb; b++)
        row[b] = cnt[b] ? row[b] / (double)cnt[b] : NAN;
    free(cnt);
    return DEM_OK;
}

/* Stores frame t if it is an MSD origin, and every Dr2(o, t - o) with t - o a lag. */
static void msd_frame(struct dem_analysis *a, uint64_t t, const double *pos)
{
    const size_t m2 = 2 * a->n_mobile;
    for (size_t k = 0; k < a->n_origins && a->origin[k] < t; k++) {
        const int32_t l = a->lag_index[t - a->origin[k]];
        if (l < 0)
            continue;
        const double *o = a->origin_pos + k * m2;
        double sum = 0.0;
        for (size_t i = 0, q = 0; i < a->n; i++) {
            if (!a->is_mobile[i])
                continue;
            const double ddx = pos[2 * i] - o[q], ddy = pos[2 * i + 1] - o[q + 1];
            sum += ddx * ddx + ddy * ddy;
            q += 2;
        }
        a->msd[k * a->n_lags + (size_t)l] = sum / (double)a->n_mobile;
    }
    const int32_t slot = a->origin_slot[t];
    if (slot >= 0) {
        double *o = a->origin_pos + (size_t)slot * m2;
        for (size_t i = 0, q = 0; i < a->n; i++)
            if (a->is_mobile[i]) {
                o[q++] = pos[2 * i];
                o[q++] = pos[2 * i + 1];
            }
    }
}

/* Radical Voronoi cells of the mobile disks, all disks passed (open set: the boundary layers
 * close the mobile cells). */
static int voronoi_frame(struct dem_analysis *a, size_t k, const double *pos)
{
    for (size_t i = 0; i < a->n; i++) {
        a->px[i] = pos[2 * i];
        a->py[i] = pos[2 * i + 1];
    }
    struct dem_voronoi v;
    int rc = dem_voronoi_init(&v, a->n, a->px, a->py, a->radius, NULL, 0);
    if (rc)
        return rc;
    double sum = 0.0, disk = 0.0, cells = 0.0;
    size_t used = 0;
    double *hist = a->vor_hist + k * (a->o.phi_bins + 2);
    for (size_t i = 0; !rc && i < a->n; i++) {
        if (!a->is_mobile[i])
            continue;
        double area;
        rc = dem_voronoi_cell(&v, i, &area);
        if (rc || !(area > 0.0))
            continue; /* unbounded (not expected for a mobile disk) or empty */
        const double ai = DEM_PI * a->radius[i] * a->radius[i], phi = ai / area;
        sum += phi;
        disk += ai;
        cells += area;
        used++;
        const double b = floor((phi - a->o.phi_lo) / a->o.phi_width);
        hist[b < 0.0 ? 0 : b >= (double)a->o.phi_bins ? a->o.phi_bins + 1 : (size_t)b + 1] += 1.0;
    }
    dem_voronoi_release(&v);
    a->vor_unbounded += a->n_mobile - used;
    a->vor_mean[k] = used ? sum / (double)used : NAN;
    a->vor_global[k] = used ? disk / cells : NAN;
    return rc;
}

/* The tail fit and the tail estimator of G_s, with and without rattlers. */
static void tail_estimates(struct dem_analysis *a)
{
    a->has_fit = dem_vanhove_tail_fit(&a->gs, 1.0, 10.0, &a->fit) == DEM_OK;
    dem_vanhove_tail_ml(&a->gs, DEM_ANALYSIS_ML_D_MIN, &a->ml);
    dem_vanhove_tail_ml(&a->gs_nr, DEM_ANALYSIS_ML_D_MIN, &a->ml_nr);
}

int dem_analysis_frame(struct dem_analysis *a, uint64_t t, const double *pos,
                       const struct dem_frame *f)
{
    if (t != a->n_seen || t >= a->n_frames)
        return an_fail(a, DEM_EINVAL, "frames must be given in order");
    memcpy(a->ring + (size_t)(t % a->ring_len) * 2 * a->n, pos, 2 * a->n * sizeof *pos);
    a->phi[t] = f->phi;
    a->z[t] = f->z;
    a->pressure[t] = f->pressure;
    a->p_cycle_min[t] = f->pressure_min;
    a->p_cycle_p05[t] = f->pressure_p05;
    a->p_cycle_p95[t] = f->pressure_p95;
    a->p_cycle_max[t] = f->pressure_max;
    int rc = DEM_OK;
    if (t >= 1)
        rc = one_cycle(a, t);
    /* the rattlers of this frame, for the cycle it starts if that one is in G_s */
    if (!rc && (double)t * a->gamma_amp >= a->o.transient)
        rc = rattlers(a, pos);
    if (!rc && t + 1 >= 2 * a->o.t_f)
        rc = coarse_grained(a, t);
    if (!rc)
        msd_frame(a, t, pos);
    for (size_t k = 0; !rc && k < a->n_vor; k++)
        if (a->vor_frame[k] == t)
            rc = voronoi_frame(a, k, pos);
    if (rc)
        return an_fail(a, rc, rc == DEM_ENOMEM ? "out of memory" : "invalid frame data");
    a->n_seen++;
    return DEM_OK;
}

/* D2min over one high-resolution cycle: reference its first frame (gamma = 0), contacts of
 * the reference frame (all disks), displacements relative to the cell's affine map
 * F = {1, gamma H / H_ref; 0, H / H_ref}, average over the mobile disks. */
int dem_analysis_hires(struct dem_analysis *a, struct dem_trajread *r, uint64_t cycle)
{
    if (r->n != a->n || memcmp(r->radius, a->radius, a->n * sizeof *a->radius))
        return an_fail(a, DEM_EFORMAT, "a high-resolution file of other disks");
    const size_t n = a->n, nf = (size_t)r->n_frames;
    double *p0 = malloc(2 * n * sizeof *p0), *p = malloc(2 * n * sizeof *p);
    double *x0 = malloc(4 * n * sizeof *x0), *d2 = malloc(n * sizeof *d2);
    struct dem_analysis_hires h = {.cycle = cycle, .n_frames = nf};
    h.gamma = zalloc(nf, sizeof *h.gamma);
    h.d2min = zalloc(nf, sizeof *h.d2min);
    h.d2min_fl = zalloc(nf, sizeof *h.d2min_fl);
    struct dem_analysis_hires *grow = realloc(a->hires, (a->n_hires + 1) * sizeof *a->hires);
    struct dem_pairs pairs = {0};
    int rc = p0 && p && x0 && d2 && h.gamma && h.d2min && h.d2min_fl && grow ? DEM_OK : DEM_ENOMEM;
    int read_failed = 0;
    if (grow)
        a->hires = grow;
    struct dem_frame f0 = {0}, f = {0};
    if (!rc)
        read_failed = (rc = dem_trajread_frame(r, 0, p0, &f0)) != 0;
    double *y0 = x0 + n, *x = x0 + 2 * n, *y = x0 + 3 * n;
    for (size_t i = 0; !rc && i < n; i++)
        x0[i] = p0[2 * i], y0[i] = p0[2 * i + 1];
    if (!rc)
        rc = dem_cluster_contacts(n, x0, y0, a->radius, &pairs);
    h.n_contacts = pairs.n;
    for (size_t k = 0; !rc && k < nf; k++) {
        read_failed = (rc = dem_trajread_frame(r, k, p, &f)) != 0;
        for (size_t i = 0; !rc && i < n; i++)
            x[i] = p[2 * i], y[i] = p[2 * i + 1];
        const double hr = f.H / f0.H, F[4] = {1.0, f.gamma * hr, 0.0, hr};
        double mean = NAN, mean_fl = NAN;
        if (!rc)
            rc = dem_d2min_contact(n, x0, y0, x, y, F, pairs.n, pairs.i, pairs.j, a->is_mobile, d2,
                                   &mean, NULL);
        if (!rc)
            rc = dem_d2min_falk_langer(n, x0, y0, x, y, NULL, pairs.n, pairs.i, pairs.j,
                                       a->is_mobile, d2, &mean_fl, NULL);
        h.gamma[k] = f.gamma;
        h.d2min[k] = mean;
        h.d2min_fl[k] = mean_fl;
    }
    dem_cluster_pairs_release(&pairs);
    free(p0);
    free(p);
    free(x0);
    free(d2);
    if (!rc && grow) {
        a->hires[a->n_hires++] = h;
        return DEM_OK;
    }
    free(h.gamma);
    free(h.d2min);
    free(h.d2min_fl);
    if (read_failed)
        return an_fail(a, rc, r->errmsg);
    return an_fail(a, rc,
                   rc == DEM_ENOMEM ? "out of memory" : "D2min: no contacts or no mobile disk");
}

/* ---- after the last frame ---------------------------------------------------------- */

/* The mean of v over the defined (finite) cycles of [t0, t1); *cnt their number. */
static double window_mean(const double *v, uint64_t t0, uint64_t t1, size_t *cnt)
{
    double sum = 0.0;
    size_t c = 0;
    for (uint64_t t = t0; t < t1; t++)
        if (isfinite(v[t])) {
            sum += v[t];
            c++;
        }
    if (cnt)
        *cnt = c;
    return c ? sum / (double)c : NAN;
}

static int smooth_all(struct dem_analysis *a)
{
    const size_t T = (size_t)a->n_seen;
    double **out[] = {&a->dx2_s15, &a->dx2_s50, &a->m_s15, &a->m_s50, &a->m_fig2d};
    for (size_t k = 0; k < sizeof out / sizeof out[0]; k++)
        if (!(*out[k] = zalloc(T, sizeof(double))))
            return DEM_ENOMEM;
    dem_stats_running_mean(T, a->dx2, 15, a->dx2_s15);
    dem_stats_running_mean(T, a->dx2, 50, a->dx2_s50);
    dem_stats_running_mean(T, a->m, 15, a->m_s15);
    dem_stats_running_mean(T, a->m, 50, a->m_s50);
    for (size_t t = 0; t < T; t++)
        a->m_fig2d[t] = t <= 100 ? a->m_s15[t] : a->m_s50[t];
    return DEM_OK;
}

/* Windows [k Dt, (k + 1) Dt) of the coarse-grained series: clustering level averaged over
 * the window, map bins normalised by the window's mean Dr_i^2 over disks and cycles (every
 * cycle has the same disks, so that is the mean of the per-cycle means). */
static int windows(struct dem_analysis *a)
{
    const uint64_t T = a->n_seen, dt = a->o.cluster_window;
    a->n_windows = (size_t)((T + dt - 1) / dt);
    a->win_start = zalloc(a->n_windows, sizeof *a->win_start);
    a->win_level = zalloc(a->n_windows, sizeof *a->win_level);
    a->win_cycles = zalloc(a->n_windows, sizeof *a->win_cycles);
    if (!a->win_start || !a->win_level || !a->win_cycles)
        return DEM_ENOMEM;
    const size_t nb = a->o.map_bins;
    for (size_t w = 0; w < a->n_windows; w++) {
        const uint64_t t0 = w * dt, t1 = t0 + dt < T ? t0 + dt : T;
        size_t c;
        a->win_start[w] = t0;
        a->win_level[w] = window_mean(a->cluster, t0, t1, &c);
        a->win_cycles[w] = c;
        const double norm = window_mean(a->dr2_cg, t0, t1, NULL);
        for (uint64_t t = t0; t < t1; t++)
            for (size_t b = 0; b < nb; b++)
                a->map[t * nb + b] /= norm;
    }
    size_t c = 0;
    double sum = 0.0;
    for (uint64_t t = 0; t < T; t++)
        if (isfinite(a->cluster[t]) && (double)t * a->gamma_amp >= a->o.transient) {
            sum += a->cluster[t];
            c++;
        }
    a->cluster_late = c ? sum / (double)c : NAN;
    return DEM_OK;
}

/* Time-averaged MSD over the origins after the transient (t_w Gamma >= transient). */
static int msd_mean(struct dem_analysis *a)
{
    a->msd_stationary = zalloc(a->n_lags, sizeof *a->msd_stationary);
    a->msd_n_stationary = zalloc(a->n_lags, sizeof *a->msd_n_stationary);
    if (!a->msd_stationary || !a->msd_n_stationary)
        return DEM_ENOMEM;
    for (size_t l = 0; l < a->n_lags; l++) {
        double sum = 0.0;
        size_t c = 0;
        for (size_t k = 0; k < a->n_origins; k++) {
            const double v = a->msd[k * a->n_lags + l];
            if ((double)a->origin[k] * a->gamma_amp >= a->o.transient && isfinite(v)) {
                sum += v;
                c++;
            }
        }
        a->msd_stationary[l] = c ? sum / (double)c : NAN;
        a->msd_n_stationary[l] = c;
    }
    return DEM_OK;
}

int dem_analysis_finish(struct dem_analysis *a)
{
    if (a->n_seen == 0)
        return an_fail(a, DEM_EINVAL, "no frame was analysed");
    int rc = smooth_all(a);
    if (!rc)
        rc = windows(a);
    if (!rc)
        rc = msd_mean(a);
    if (rc)
        return an_fail(a, rc, "out of memory");
    tail_estimates(a);
    return DEM_OK;
}

/* ---- output (schema/analysis.md) --------------------------------------------------- */

/* The per-cycle columns, in CSV order (t_w comes first). */
struct column {
    const char *name;
    size_t offset; /* of the double * in struct dem_analysis */
};
#define COL(name, field)                                                                           \
    {                                                                                              \
        name, offsetof(struct dem_analysis, field)                                                 \
    }
static const struct column columns[] = {
    COL("phi", phi),
    COL("dx2", dx2),
    COL("dx2_s15", dx2_s15),
    COL("dx2_s50", dx2_s50),
    COL("M", m),
    COL("M_s15", m_s15),
    COL("M_s50", m_s50),
    COL("p_dx_gt3", p_dx_gt3),
    COL("alpha2", alpha2),
    COL("M_fig2d", m_fig2d),
    COL("M_xy", m_xy),
    COL("dr2_cg", dr2_cg),
    COL("cluster", cluster),
    COL("z", z),
    COL("pressure", pressure),
    COL("pressure_cycle_min", p_cycle_min),
    COL("pressure_cycle_p05", p_cycle_p05),
    COL("pressure_cycle_p95", p_cycle_p95),
    COL("pressure_cycle_max", p_cycle_max),
};

static const double *column(const struct dem_analysis *a, size_t k)
{
    const double *const *p = (const double *const *)((const char *)a + columns[k].offset);
    return *p;
}

static void write_cycles(const struct dem_analysis *a, struct dem_h5 *h, int64_t *tw)
{
    const size_t T = (size_t)a->n_seen;
    dem_h5_group(h, "/cycles");
    for (size_t t = 0; t < T; t++)
        tw[t] = (int64_t)t;
    dem_h5_write(h, "/cycles/t_w", H5T_NATIVE_INT64, T, 0, tw);
    for (size_t k = 0; k < sizeof columns / sizeof columns[0]; k++) {
        char name[64];
        snprintf(name, sizeof name, "/cycles/%s", columns[k].name);
        dem_h5_write(h, name, H5T_NATIVE_DOUBLE, T, 0, column(a, k));
    }
}

/* The pressure band of the run (attributes of /cycles): the extremes over every cycle's
 * steps and over the frames, relative to the target p_target, and how many cycles and frames
 * hold the model's bands (MODEL.md 5: 10% in the cycle, 3% at the frames). */
static void write_pressure_band(const struct dem_analysis *a, struct dem_h5 *h, double p_target)
{
    double lo = INFINITY, hi = -INFINITY, flo = INFINITY, fhi = -INFINITY;
    uint64_t n_cycles = 0, n_within = 0, n_frames = 0, n_frames_within = 0;
    for (uint64_t t = 1; t < a->n_seen; t++) {
        const double mn = a->p_cycle_min[t] / p_target - 1.0;
        const double mx = a->p_cycle_max[t] / p_target - 1.0;
        const double f = a->pressure[t] / p_target - 1.0;
        if (isfinite(mn) && isfinite(mx)) {
            lo = mn < lo ? mn : lo;
            hi = mx > hi ? mx : hi;
            n_cycles++;
            n_within += mn >= -0.10 && mx <= 0.10;
        }
        if (isfinite(f)) {
            flo = f < flo ? f : flo;
            fhi = f > fhi ? f : fhi;
            n_frames++;
            n_frames_within += fabs(f) <= 0.03;
        }
    }
    dem_h5_attr_double(h, "/cycles", "pressure_target", p_target);
    dem_h5_attr_double(h, "/cycles", "pressure_band_lo", n_cycles ? lo : NAN);
    dem_h5_attr_double(h, "/cycles", "pressure_band_hi", n_cycles ? hi : NAN);
    dem_h5_attr_u64(h, "/cycles", "pressure_band_n_cycles", n_cycles);
    dem_h5_attr_u64(h, "/cycles", "pressure_band_n_cycles_within", n_within);
    dem_h5_attr_double(h, "/cycles", "pressure_frames_lo", n_frames ? flo : NAN);
    dem_h5_attr_double(h, "/cycles", "pressure_frames_hi", n_frames ? fhi : NAN);
    dem_h5_attr_u64(h, "/cycles", "pressure_frames_n", n_frames);
    dem_h5_attr_u64(h, "/cycles", "pressure_frames_n_within", n_frames_within);
}

static int write_vanhove(const struct dem_analysis *a, struct dem_h5 *h)
{
    const struct dem_vanhove *g = &a->gs;
    double *d = zalloc(2 * g->n_bins, sizeof *d);
    if (!d)
        return DEM_ENOMEM;
    double *dens = d + g->n_bins;
    for (size_t k = 0; k < g->n_bins; k++)
        d[k] = (k + 0.5) * g->width;
    if (dem_vanhove_density(g, dens))
        for (size_t k = 0; k < g->n_bins; k++)
            dens[k] = NAN;
    dem_h5_group(h, "/vanhove");
    dem_h5_write(h, "/vanhove/d_x", H5T_NATIVE_DOUBLE, g->n_bins, 0, d);
    dem_h5_write(h, "/vanhove/density", H5T_NATIVE_DOUBLE, g->n_bins, 0, dens);
    dem_h5_write(h, "/vanhove/count", H5T_NATIVE_DOUBLE, g->n_bins, 0, g->count);
    dem_h5_attr_double(h, "/vanhove", "bin_width", g->width);
    dem_h5_attr_double(h, "/vanhove", "n_total", g->n_total);
    dem_h5_attr_double(h, "/vanhove", "n_over", g->n_over);
    dem_h5_attr_u64(h, "/vanhove", "n_cycles", a->gs_cycles);
    dem_h5_attr_double(h, "/vanhove", "t_w_first", a->gs_cycles ? (double)a->gs_first : NAN);
    dem_h5_attr_double(h, "/vanhove", "t_w_last", a->gs_cycles ? (double)a->gs_last : NAN);
    dem_h5_attr_double(h, "/vanhove", "xi", a->has_fit ? a->fit.xi : NAN);
    dem_h5_attr_double(h, "/vanhove", "xi_err", a->has_fit ? a->fit.xi_err : NAN);
    dem_h5_attr_double(h, "/vanhove", "fit_log_amplitude", a->has_fit ? a->fit.log_amplitude : NAN);
    dem_h5_attr_double(h, "/vanhove", "fit_d_lo", a->fit.d_lo);
    dem_h5_attr_double(h, "/vanhove", "fit_d_hi", a->fit.d_hi);
    dem_h5_attr_u64(h, "/vanhove", "fit_n_bins", a->fit.n_bins_used);
    dem_h5_attr_double(h, "/vanhove", "xi_ml", a->ml.xi);
    dem_h5_attr_double(h, "/vanhove", "xi_ml_err", a->ml.xi_err);
    dem_h5_attr_double(h, "/vanhove", "ml_d_lo", a->ml.d_lo);
    dem_h5_attr_double(h, "/vanhove", "ml_n_tail", a->ml.n_tail);
    const struct dem_vanhove *r = &a->gs_nr;
    dem_h5_write(h, "/vanhove/count_no_rattlers", H5T_NATIVE_DOUBLE, r->n_bins, 0, r->count);
    dem_h5_attr_double(h, "/vanhove", "n_total_no_rattlers", r->n_total);
    dem_h5_attr_double(h, "/vanhove", "n_over_no_rattlers", r->n_over);
    dem_h5_attr_double(h, "/vanhove", "xi_ml_no_rattlers", a->ml_nr.xi);
    dem_h5_attr_double(h, "/vanhove", "xi_ml_err_no_rattlers", a->ml_nr.xi_err);
    dem_h5_attr_double(h, "/vanhove", "ml_n_tail_no_rattlers", a->ml_nr.n_tail);
    dem_h5_attr_double(h, "/vanhove", "rattler_fraction",
                       a->gs_cycles ? a->rattler_sum / (double)a->gs_cycles : NAN);
    dem_h5_attr_double(h, "/vanhove", "tail_rattler_share",
                       a->tail_n > 0.0 ? a->tail_n_rattler / a->tail_n : NAN);
    free(d);
    return DEM_OK;
}

static void write_u64s(struct dem_h5 *h, const char *name, const uint64_t *v, size_t n)
{
    dem_h5_write(h, name, H5T_NATIVE_UINT64, n, 0, v);
}

static void write_msd(const struct dem_analysis *a, struct dem_h5 *h)
{
    dem_h5_group(h, "/msd");
    write_u64s(h, "/msd/origin", a->origin, a->n_origins);
    write_u64s(h, "/msd/lag", a->lag, a->n_lags);
    const size_t shape[2] = {a->n_origins, a->n_lags};
    dem_h5_write_nd(h, "/msd/value", H5T_NATIVE_DOUBLE, 2, shape, a->msd);
    dem_h5_write(h, "/msd/stationary_mean", H5T_NATIVE_DOUBLE, a->n_lags, 0, a->msd_stationary);
    write_u64s(h, "/msd/stationary_n_origins", a->msd_n_stationary, a->n_lags);
}

static int write_spatial(const struct dem_analysis *a, struct dem_h5 *h)
{
    const size_t nb = a->o.map_bins, pb = a->o.phi_bins;
    double *edges = zalloc((nb > pb ? nb : pb) + 1, sizeof *edges);
    if (!edges)
        return DEM_ENOMEM;
    dem_h5_group(h, "/clustering");
    write_u64s(h, "/clustering/window_start", a->win_start, a->n_windows);
    dem_h5_write(h, "/clustering/level", H5T_NATIVE_DOUBLE, a->n_windows, 0, a->win_level);
    write_u64s(h, "/clustering/n_cycles", a->win_cycles, a->n_windows);
    dem_h5_attr_double(h, "/clustering", "late_mean", a->cluster_late);
    dem_h5_group(h, "/stmap");
    const size_t shape[2] = {(size_t)a->n_seen, nb};
    dem_h5_write_nd(h, "/stmap/value", H5T_NATIVE_DOUBLE, 2, shape, a->map);
    for (size_t b = 0; b <= nb; b++)
        edges[b] = a->L * ((double)b / (double)nb - 0.5);
    dem_h5_write(h, "/stmap/x_edges", H5T_NATIVE_DOUBLE, nb + 1, 0, edges);
    dem_h5_group(h, "/voronoi");
    write_u64s(h, "/voronoi/frame", a->vor_frame, a->n_vor);
    dem_h5_write(h, "/voronoi/mean_phi", H5T_NATIVE_DOUBLE, a->n_vor, 0, a->vor_mean);
    dem_h5_write(h, "/voronoi/phi_cells", H5T_NATIVE_DOUBLE, a->n_vor, 0, a->vor_global);
    dem_h5_write(h, "/voronoi/hist", H5T_NATIVE_DOUBLE, a->n_vor, pb + 2, a->vor_hist);
    for (size_t b = 0; b <= pb; b++)
        edges[b] = a->o.phi_lo + (double)b * a->o.phi_width;
    dem_h5_write(h, "/voronoi/phi_edges", H5T_NATIVE_DOUBLE, pb + 1, 0, edges);
    dem_h5_attr_u64(h, "/voronoi", "n_mobile_unbounded", a->vor_unbounded);
    free(edges);
    return DEM_OK;
}

static void write_hires(const struct dem_analysis *a, struct dem_h5 *h)
{
    dem_h5_group(h, "/d2min");
    for (size_t k = 0; k < a->n_hires; k++) {
        const struct dem_analysis_hires *c = &a->hires[k];
        char g[64], name[96];
        snprintf(g, sizeof g, "/d2min/c%06llu", (unsigned long long)c->cycle);
        dem_h5_group(h, g);
        dem_h5_attr_u64(h, g, "cycle", c->cycle);
        dem_h5_attr_u64(h, g, "n_contacts", c->n_contacts);
        snprintf(name, sizeof name, "%s/gamma", g);
        dem_h5_write(h, name, H5T_NATIVE_DOUBLE, c->n_frames, 0, c->gamma);
        snprintf(name, sizeof name, "%s/d2min", g);
        dem_h5_write(h, name, H5T_NATIVE_DOUBLE, c->n_frames, 0, c->d2min);
        snprintf(name, sizeof name, "%s/d2min_falk_langer", g);
        dem_h5_write(h, name, H5T_NATIVE_DOUBLE, c->n_frames, 0, c->d2min_fl);
    }
}

static void write_settings(const struct dem_analysis *a, struct dem_h5 *h)
{
    const struct dem_analysis_opts *o = &a->o;
    dem_h5_group(h, "/settings");
    dem_h5_attr_u64(h, "/settings", "t_f", o->t_f);
    dem_h5_attr_double(h, "/settings", "top_fraction", o->top_fraction);
    dem_h5_attr_u64(h, "/settings", "cluster_window", o->cluster_window);
    dem_h5_attr_u64(h, "/settings", "msd_every", o->msd_every);
    dem_h5_attr_u64(h, "/settings", "voronoi_every", o->voronoi_every);
    dem_h5_attr_double(h, "/settings", "transient", o->transient);
    dem_h5_attr_double(h, "/settings", "gs_fit_d_min", 1.0);
    dem_h5_attr_double(h, "/settings", "gs_fit_min_count", 10.0);
}

int dem_analysis_write(struct dem_analysis *a, const char *path, const double *param,
                       int is_complete)
{
    char tmp[PATH_MAX];
    if (dem_file_name(tmp, sizeof tmp, "%s.tmp", path))
        return an_fail(a, DEM_EINVAL, "output path too long");
    struct dem_h5 h;
    const size_t T = (size_t)a->n_seen;
    const size_t hint = T * (a->o.map_bins + 24) * 8 + a->n_origins * a->n_lags * 8 + (1u << 20);
    int rc = dem_h5_create_userblock(&h, tmp, 0, hint, a->errmsg, sizeof a->errmsg);
    if (rc)
        return rc;
    int64_t *tw = zalloc(T, sizeof *tw);
    rc = tw ? DEM_OK : DEM_ENOMEM;
    if (!rc) {
        dem_h5_group(&h, "/demq");
        dem_h5_attr_string(&h, "/demq", "format", AN_FORMAT);
        dem_h5_attr_u64(&h, "/demq", "format_version", AN_VERSION);
        dem_h5_attr_string(&h, "/demq", "creator", "demq-engine " DEM_VERSION);
        dem_h5_attr_u64(&h, "/demq", "n_frames", a->n_seen);
        dem_h5_attr_u64(&h, "/demq", "n_mobile", a->n_mobile);
        dem_h5_attr_u64(&h, "/demq", "is_complete", is_complete != 0);
        dem_h5_group(&h, "/parameters");
        for (size_t q = 0; q < DEM_TRAJ_N_PARAMS; q++)
            dem_h5_attr_double(&h, "/parameters", dem_traj_param_names[q], param[q]);
        write_settings(a, &h);
        write_cycles(a, &h, tw);
        write_pressure_band(a, &h, param[DEM_TRAJ_PRESSURE]);
        rc = write_vanhove(a, &h);
    }
    if (!rc) {
        write_msd(a, &h);
        rc = write_spatial(a, &h);
    }
    if (!rc)
        write_hires(a, &h);
    free(tw);
    int rc_close = dem_h5_close(&h);
    if (rc == DEM_ENOMEM)
        an_fail(a, rc, "out of memory");
    if (!rc)
        rc = rc_close;
    if (!rc)
        rc = dem_file_commit_path(tmp, path, a->errmsg, sizeof a->errmsg);
    if (rc)
        remove(tmp);
    return rc;
}

static void csv_value(FILE *fp, double v)
{
    if (isfinite(v))
        fprintf(fp, ",%.17g", v);
    else
        fputs(",nan", fp);
}

int dem_analysis_write_csv(struct dem_analysis *a, const char *path)
{
    char tmp[PATH_MAX];
    if (dem_file_name(tmp, sizeof tmp, "%s.tmp", path))
        return an_fail(a, DEM_EINVAL, "output path too long");
    FILE *fp = fopen(tmp, "w");
    if (!fp) {
        snprintf(a->errmsg, sizeof a->errmsg, "cannot create '%.400s': %s", tmp, strerror(errno));
        return DEM_EIO;
    }
    fputs("t_w", fp);
    for (size_t k = 0; k < sizeof columns / sizeof columns[0]; k++)
        fprintf(fp, ",%s", columns[k].name);
    fputc('\n', fp);
    for (uint64_t t = 0; t < a->n_seen; t++) {
        fprintf(fp, "%llu", (unsigned long long)t);
        for (size_t k = 0; k < sizeof columns / sizeof columns[0]; k++)
            csv_value(fp, column(a, k)[t]);
        fputc('\n', fp);
    }
    if (ferror(fp)) {
        fclose(fp);
        remove(tmp);
        snprintf(a->errmsg, sizeof a->errmsg, "cannot write '%.400s'", tmp);
        return DEM_EIO;
    }
    int rc = dem_file_commit(fp, tmp, path, a->errmsg, sizeof a->errmsg);
    if (rc)
        remove(tmp);
    return rc;
}
