/* dem_analysis.h - libdemq-analysis, the observables of MODEL.md section 6: pure functions on
 * arrays of positions, radii and displacements (voronoi.c, d2min.c, stats.c, vanhove.c,
 * cluster.c), the streaming analysis of one job's trajectory into analysis.h5 (analysis.c) and
 * the sweep level (sweep.c). Like the rest of the engine they never print and never exit: they
 * return 0 or a negative DEM_E* code. */
#ifndef DEM_ANALYSIS_H
#define DEM_ANALYSIS_H

#include "dem_core.h"
#include "dem_io.h"

/* Radical (Laguerre) Voronoi tessellation (voronoi.c). The cell of disk i is the set of points
 * p whose power distance |p - x_i|^2 - R_i^2 is the smallest over all disks (and, in a periodic
 * box, all their images). For two disk sizes this is the correct generalisation of the Voronoi
 * cell: the boundary between two touching disks passes through their contact point, and the
 * cells tile the plane. The local packing fraction is phi_i = pi R_i^2 / V_i.
 */
/* Area reported for a cell that is not bounded (non-periodic tessellation only: the disks on
 * the hull of the set, e.g. the outer boundary layer of the shear cell). */
#define DEM_VORONOI_UNBOUNDED (-1.0)

struct dem_voronoi_cand;

/* A tessellation workspace (caller-owned: dem_voronoi_init / dem_voronoi_release). It keeps
 * a copy of the positions (wrapped into the box when periodic) and a cell list; after
 * dem_voronoi_cell() the polygon of that one cell is in vx, vy (absolute coordinates, around
 * the disk's wrapped centre, counter-clockwise) with nbr[k] the disk whose half-plane bounds
 * the edge from vertex k to vertex k + 1 (-1: the edge is on the construction square, i.e. the
 * cell is unbounded). */
struct dem_voronoi {
    size_t n;
    int is_periodic;
    struct dem_box box;    /* periodic: the box; otherwise the bounding box of the centres */
    double *x, *y, *r;     /* copies, wrapped into the box when periodic */
    double r_max, spacing; /* largest radius, mean spacing sqrt(area / n) */
    /* cell list */
    size_t ncx, ncy;
    double hx, hy;
    size_t *cell_first; /* ncx * ncy + 1 offsets into cell_item */
    size_t *cell_item;
    /* candidate neighbours of the current cell (offset from the centre, index; voronoi.c) */
    size_t n_cand, cap_cand;
    struct dem_voronoi_cand *cand;
    /* the current cell polygon */
    size_t nv, cap_v;
    double *vx, *vy;
    long *nbr;
    double *sx, *sy; /* the clipping buffer (cap_v) */
    long *snbr;
    double rc_used; /* the cutoff that made the last cell certain */
};

/* Sets up the workspace for n disks at (x, y) with radii r. is_periodic: box is periodic in x
 * and y (box->lx, ly > 0 required); otherwise box is ignored (may be NULL) and the disks on
 * the hull get unbounded cells. Radii must be >= 0. DEM_EINVAL on bad input, DEM_ENOMEM. */
int dem_voronoi_init(struct dem_voronoi *v, size_t n, const double *x, const double *y,
                     const double *r, const struct dem_box *box, int is_periodic);
void dem_voronoi_release(struct dem_voronoi *v);

/* Computes the cell of disk i into v->vx, vy, nbr, nv and its area into *area
 * (DEM_VORONOI_UNBOUNDED for an unbounded cell; 0 for an empty cell, possible only for
 * strongly overlapping disks). The neighbour search starts at a cutoff of
 * 2 r_max + 3 spacings and doubles until no disk beyond the cutoff can cut the cell. */
int dem_voronoi_cell(struct dem_voronoi *v, size_t i, double *area);

/* All cell areas (area[n]) in one call: init, every cell, release. */
int dem_voronoi_areas(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, int is_periodic, double *area);

/* phi_i = pi r_i^2 / area_i; -1 where the cell is unbounded or empty. */
void dem_voronoi_local_phi(size_t n, const double *r, const double *area, double *phi);

/* ---- non-affine motion over a cycle (d2min.c) ---------------------------------------- */

/* Contact-based D2min, the paper's definition (MODEL.md section 6):
 *     d_i = dr_i - sum_{j in contacts(i)} dr_j / N_i,   D2min = < |d_i|^2 >,
 * with the displacement taken relative to the imposed affine deformation of the cell,
 *     dr_i = x_i - F x0_i,
 * F the 2 x 2 deformation gradient from the reference frame (gamma = 0 at the start of the
 * cycle) to the current one, row-major {Fxx, Fxy, Fyx, Fyy}; for the shear cell
 * F = {1, gamma H/H0, 0, H/H0}; NULL means the identity. Without removing F, a homogeneous
 * deformation E would leave d_i = E (x0_i - mean of x0_j) != 0 wherever a disk is off the
 * centroid of its contacts; with it, any translation plus the cell's own affine deformation
 * gives d_i = 0 (VERIFICATION A5). The origin of the coordinates does not matter: it shifts
 * every dr_i by the same vector, which the neighbour mean removes.
 * Contacts: n_pairs pairs (pi[k], pj[k]) of the reference frame, each listed once. Positions
 * are unwrapped (continuous in time). d2[i] = |d_i|^2, or -1 for a disk without contacts;
 * *mean averages d2 over the disks with is_included[i] (NULL: all) and N_i > 0, *n_used their
 * number. DEM_EINVAL on a bad index or when no disk qualifies. */
int dem_d2min_contact(size_t n, const double *x0, const double *y0, const double *x,
                      const double *y, const double F[4], size_t n_pairs, const uint32_t *pi,
                      const uint32_t *pj, const uint8_t *is_included, double *d2, double *mean,
                      size_t *n_used);

/* Falk-Langer D2min over the same contacts, the local best affine fit:
 *     D2min_i = min_E sum_j |(dr_j - dr_i) - E (x0_j - x0_i)|^2 / N_i,
 * zero for any affine field, whatever its gradient. x0_j - x0_i is taken in the minimum image
 * of box when box is not NULL. d2[i] = -1 where the fit is undetermined (N_i < 2 or collinear
 * contacts); mean and n_used as above. */
int dem_d2min_falk_langer(size_t n, const double *x0, const double *y0, const double *x,
                          const double *y, const struct dem_box *box, size_t n_pairs,
                          const uint32_t *pi, const uint32_t *pj, const uint8_t *is_included,
                          double *d2, double *mean, size_t *n_used);

/* ---- statistics of one-cycle displacements (stats.c) --------------------------------- */

/* Memory function M = - < dx_i(t_w - 1, 1) . dx_i(t_w, 1) > / < |dx_i(t_w, 1)|^2 > over the
 * disks with is_included[i] (NULL: all): (dxp, dyp) the previous cycle's displacements,
 * (dx, dy) this cycle's. M = 1 for exact back-and-forth motion (the paper's sign), 0 for
 * uncorrelated steps. DEM_EINVAL if no disk or no motion. */
int dem_stats_memory(size_t n, const double *dxp, const double *dyp, const double *dx,
                     const double *dy, const uint8_t *is_included, double *m);

/* 2D non-Gaussian parameter alpha_2 = <r^4> / (2 <r^2>^2) - 1 of displacements (dx, dy):
 * 0 for a Gaussian, -1/2 for steps of one fixed length. DEM_EINVAL if no disk or no motion. */
int dem_stats_alpha2(size_t n, const double *dx, const double *dy, const uint8_t *is_included,
                     double *alpha2);

/* Centred running mean of width w over a series: out[t] = mean of in[t - w/2 .. t + w - 1 - w/2]
 * (integer division: width 15 is t - 7 .. t + 7, width 50 is t - 25 .. t + 24); NaN where the
 * window does not fit in 0 .. n - 1 or holds a NaN. in and out must not overlap. */
int dem_stats_running_mean(size_t n, const double *in, size_t width, double *out);

/* ---- self Van Hove function (vanhove.c) ---------------------------------------------- */

/* A histogram of |d_i| / scale over many frames: bin k is [k width, (k + 1) width); values
 * beyond the last bin are counted in n_over. The density G_s = count / (n_total width)
 * integrates to 1 - n_over / n_total. */
struct dem_vanhove {
    size_t n_bins;
    double width;
    double *count;  /* n_bins */
    double n_total; /* every value added */
    double n_over;  /* values >= n_bins width */
};
int dem_vanhove_init(struct dem_vanhove *g, size_t n_bins, double width);
void dem_vanhove_release(struct dem_vanhove *g);
/* Adds |d[i]| / scale for the disks with is_included[i] (NULL: all). */
int dem_vanhove_add(struct dem_vanhove *g, size_t n, const double *d, double scale,
                    const uint8_t *is_included);
int dem_vanhove_density(const struct dem_vanhove *g, double *density);
/* Fit of the tail G_s ~ A exp(-d / xi): weighted least squares of ln G_s against the bin centre
 * (weights: the counts) over the bins from the first whose centre is >= d_min up to the last
 * of the contiguous run with count >= min_count. d_lo, d_hi: the range used; xi_err: the
 * standard error of the fit. DEM_EINVAL (xi NaN) with fewer than 3 bins or no decay. */
struct dem_vanhove_fit {
    double xi, xi_err, log_amplitude;
    double d_lo, d_hi;
    size_t n_bins_used;
};
int dem_vanhove_tail_fit(const struct dem_vanhove *g, double d_min, double min_count,
                         struct dem_vanhove_fit *fit);
/* The tail estimator (maximum likelihood): the values d >= d_lo, d_lo the first bin edge at or
 * above d_min, taken as an exponential G_s ~ exp(-d / xi) sampled in the histogram's bins (a
 * geometric law of the bin index j = 0, 1, ... above d_lo, P(j) = (1 - q) q^j, q = exp(-w / xi)),
 * with the values beyond the last bin as censored there (P(j >= K) = q^K). Its maximum is
 * closed-form: q = (S + K n_over) / (n_in + S + K n_over), S = sum_j j n_j over the n_in values
 * in the bins. xi_err is the asymptotic standard error (Fisher information); n_tail the values
 * used. Unlike the fit above it weighs every tail value once, whatever the bins' counts, and its
 * range does not depend on the statistics: it does not drift into the core as counts grow.
 * For an exponential tail it returns its xi at any d_min (normalised by the rms, a Laplace law
 * gives 1 / sqrt 2); for a Gaussian the mean excess above d_min (0.373 at d_min = 2).
 * DEM_EINVAL (xi NaN) with fewer than 10 tail values or all of them in the first bin. */
struct dem_vanhove_ml {
    double xi, xi_err, d_lo;
    double n_tail;
};
int dem_vanhove_tail_ml(const struct dem_vanhove *g, double d_min, struct dem_vanhove_ml *ml);

/* ---- contacts and clusters (cluster.c) ----------------------------------------------- */

/* A list of pairs (i[k], j[k]), i < j. */
struct dem_pairs {
    size_t n, cap;
    uint32_t *i, *j;
};
void dem_cluster_pairs_release(struct dem_pairs *p);
/* Every pair of disks in contact, r_ij < R_i + R_j, from positions and radii (open geometry,
 * no periodic images), by binning; out is initialised here. DEM_EINVAL for non-finite input or
 * a set so sparse its bounding box would need more than about 4 bins per disk. */
int dem_cluster_contacts(size_t n, const double *x, const double *y, const double *r,
                         struct dem_pairs *out);
/* Labels the round(fraction m) (at least 1) disks with the largest finite value among the m
 * included ones (ties: lower index first); *n_labelled their number. */
int dem_cluster_top(size_t n, const double *value, const uint8_t *is_included, double fraction,
                    uint8_t *is_labelled, size_t *n_labelled);
/* Clustering level: the size of the largest connected component of the labelled disks, two
 * labelled disks being connected when in contact (r_ij < R_i + R_j; minimum image of box when
 * box is not NULL), divided by the number labelled; *largest (may be NULL) the size. O(m^2)
 * in the m labelled disks. DEM_EINVAL if none is labelled. */
int dem_cluster_level(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, const uint8_t *is_labelled, double *level,
                      size_t *largest);

/* ---- the analysis of one job's trajectory (analysis.c; schema/analysis.md) ------------- */

/* The lower end of the tail estimator's range (d_x in units of each cycle's rms). */
#define DEM_ANALYSIS_ML_D_MIN 2.0

/* Settings; dem_analysis_defaults() gives the documented ones (docs/analysis.md). */
struct dem_analysis_opts {
    uint64_t t_f;             /* filter of the coarse-grained displacement (15) */
    double top_fraction;      /* labelled fraction for the clustering level (0.05) */
    uint64_t cluster_window;  /* Dt: windows [k Dt, (k + 1) Dt) (100 cycles) */
    uint64_t msd_every;       /* MSD origins every this many cycles, plus log-spaced (100) */
    uint64_t voronoi_every;   /* Voronoi frames every this many cycles, plus the last (100) */
    double transient;         /* cycles with t_w Gamma < transient are the transient (20) */
    double gs_width;          /* G_s bin width in d_x (0.1) ... */
    size_t gs_bins;           /* ... and bins (200: d_x < 20) */
    size_t map_bins;          /* bins along x of the spatio-temporal map (40) */
    double phi_lo, phi_width; /* histogram of phi_i: bins from phi_lo of phi_width (0.5, ... */
    size_t phi_bins;          /* ... 0.005, 120: up to 1.1), plus under- and overflow */
};
void dem_analysis_defaults(struct dem_analysis_opts *o);

/* D2min over one high-resolution cycle. */
struct dem_analysis_hires {
    uint64_t cycle;
    size_t n_frames, n_contacts;
    double *gamma, *d2min, *d2min_fl;
};

/* The streaming analysis: init, dem_analysis_frame() for frames 0, 1, ... in order,
 * dem_analysis_hires() for each high-resolution file, dem_analysis_finish(), then the writers.
 * Per-cycle series have n_frames entries, NaN where a definition needs frames that are not
 * there (dx2 of the last frame, M of frames 0 and the last, the coarse-grained quantities of
 * the first t_f - 1 and the last t_f frames, smoothed values whose window does not fit). */
struct dem_analysis {
    struct dem_analysis_opts o;
    size_t n, n_mobile;
    uint64_t n_frames, n_seen;
    double gamma_amp, L, xc;
    double *radius;
    uint8_t *is_mobile;
    /* per cycle t_w */
    double *phi, *dx2, *m, *m_xy, *alpha2, *p_dx_gt3, *dr2_cg, *cluster, *z, *pressure;
    /* the pressure band of the cycle that ends at frame t_w (the trajectory's, NaN at 0) */
    double *p_cycle_min, *p_cycle_p05, *p_cycle_p95, *p_cycle_max;
    double *dx2_s15, *dx2_s50, *m_s15, *m_s50, *m_fig2d; /* after finish */
    double *map;                                         /* n_frames x map_bins */
    /* G_s of cycles after the transient, and its tail fit */
    struct dem_vanhove gs;
    uint64_t gs_cycles, gs_first, gs_last;
    struct dem_vanhove_fit fit;
    int has_fit;
    /* its tail estimator (dem_vanhove_tail_ml, d_x >= DEM_ANALYSIS_ML_D_MIN), and the same G_s
     * without the rattlers of each cycle's first frame (each cycle scaled by the rms of the
     * disks kept) */
    struct dem_vanhove_ml ml, ml_nr;
    struct dem_vanhove gs_nr;
    double mu;                     /* for the rattler rule: set by the caller (NaN: 3 contacts) */
    uint8_t *is_rattler;           /* of the frame before the current one */
    uint8_t *nr_mask;              /* scratch: mobile and not a rattler */
    double *rat_x;                 /* scratch: 2 n coordinates */
    double rattler_sum;            /* rattler fraction summed over the G_s cycles */
    double tail_n, tail_n_rattler; /* d_x > 3 values of the G_s cycles, and those of rattlers */
    /* MSD */
    size_t n_origins, n_lags;
    uint64_t *origin, *lag;
    int32_t *lag_index, *origin_slot; /* per frame: index in lag[] / origin[], or -1 */
    double *origin_pos;               /* n_origins x n_mobile x 2 */
    double *msd;                      /* n_origins x n_lags, NaN where origin + lag > last */
    double *msd_stationary;           /* n_lags: mean over origins after the transient */
    uint64_t *msd_n_stationary;
    /* clustering windows */
    size_t n_windows;
    uint64_t *win_start, *win_cycles;
    double *win_level, cluster_late;
    /* Voronoi */
    size_t n_vor;
    uint64_t *vor_frame, vor_unbounded;
    double *vor_mean, *vor_global, *vor_hist; /* vor_hist: n_vor x (phi_bins + 2) */
    /* D2min */
    size_t n_hires;
    struct dem_analysis_hires *hires;
    /* scratch: ring of the last frames, displacements, labels */
    size_t ring_len;
    double *ring, *dx, *dy, *dxp, *dyp, *zero, *cgx, *cgy, *cg2, *px, *py;
    uint8_t *label;
    char errmsg[512];
};
int dem_analysis_init(struct dem_analysis *a, const struct dem_analysis_opts *o, size_t n,
                      const double *radius, const uint8_t *boundary, uint64_t n_frames,
                      double gamma_amp, double L, double xc);
/* Frame t (positions n x 2 as in the file, f its scalars). */
int dem_analysis_frame(struct dem_analysis *a, uint64_t t, const double *pos,
                       const struct dem_frame *f);
/* One high-resolution cycle (r: its file, opened with dem_trajread_open_file). */
int dem_analysis_hires(struct dem_analysis *a, struct dem_trajread *r, uint64_t cycle);
int dem_analysis_finish(struct dem_analysis *a);
/* analysis.h5 (param: the trajectory's DEM_TRAJ_N_PARAMS parameters) and the per-cycle CSV,
 * each written as PATH.tmp, fsync'ed and renamed. */
int dem_analysis_write(struct dem_analysis *a, const char *path, const double *param,
                       int is_complete);
int dem_analysis_write_csv(struct dem_analysis *a, const char *path);
void dem_analysis_release(struct dem_analysis *a);

/* ---- the sweep level: phi_f and the state diagram (sweep.c; docs/analysis.md) --------- */

/* The rules (dem_sweep_rules_defaults gives the documented values). */
struct dem_sweep_rules {
    double stationary_drift;    /* stationary: |drift| + stationary_z x its standard error below
                                 * this (1e-4) ... */
    double stationary_z;        /* ... (2) */
    double stationary_fraction; /* Gamma_opt stationary: the deciding points' drift below this
                                 * fraction of the phi_f difference they decide (0.25) */
    double transient;           /* the transient ends at t_w Gamma = this (20, the paper's) ... */
    uint64_t transient_min_cycles; /* ... if at least this many cycles follow it (10) and the last
                                    * ceil(T / 10) */
    double xi_crossover;           /* the G_s tail's xi at Gamma_C (1.58, the paper's) */
    double caged_ratio;            /* caged: MSD(lag_long) / MSD(lag_short) below this (2) ... */
    uint64_t lag_short, lag_long;  /* ... of the time-averaged MSD (lags 10 and 100) */
    uint64_t boot_replicates;      /* seed-bootstrap replicates (2000) ... */
    uint64_t boot_seed;            /* ... drawn from dem_rng seeded with this (20) */
    /* the cross-checks of Gamma_C (issue 20; docs/analysis.md) */
    double aging_slope;       /* Gamma_C^aging: d ln Dx2(1) / d ln t_w rises above this (-0.05) */
    double msd_alpha;         /* Gamma_C^MSD: the long-lag MSD exponent rises to this (0.9) ... */
    uint64_t msd_lag_min;     /* ... fitted over the lags >= this (10) ... */
    uint64_t msd_min_origins; /* ... whose stationary mean has at least this many origins (3) */
    double d2min_ratio;       /* Gamma_C^D2min: D2min(0*) / D2min(Gamma) rises to this (1) */
};
void dem_sweep_rules_defaults(struct dem_sweep_rules *r);

/* phi_f = mean of phi over the last ceil(n / 10) frames; drift = least-squares slope of phi
 * against t_w over the last half (frames n/2 .. n - 1) times the cycles it spans (NaN with
 * fewer than 3 frames there). */
int dem_sweep_phi_final(size_t n, const double *phi, double *phi_f, double *drift);
/* Least-squares slope of y[from .. n - 1] against the index and its standard error (from the
 * residuals, as if they were independent); NaN for both with fewer than 3 values. */
int dem_sweep_slope(size_t n, const double *y, size_t from, double *slope, double *err);
/* The first frame after the transient of a run of n frames at amplitude gamma: the first t_w
 * with t_w gamma >= r->transient if at least max(transient_min_cycles, ceil(n / 10)) frames
 * follow from it (*is_cut = 1), else n / 2, the last half (*is_cut = 0). */
size_t dem_sweep_window(size_t n, double gamma, const struct dem_sweep_rules *r, int *is_cut);
/* The first k >= from where y goes from above level to at most level between x[k] and
 * x[k + 1] (non-finite values skipped), interpolated linearly in x; DEM_EINVAL and NaN if
 * there is none. */
int dem_sweep_crossing(size_t n, const double *x, const double *y, double level, size_t from,
                       double *x_cross);
/* The same for y rising: the first k >= from with y[k] < level and y[k + 1] >= level. */
int dem_sweep_crossing_up(size_t n, const double *x, const double *y, double level, size_t from,
                          double *x_cross);
/* Least-squares slope of ln y against ln x over the pairs with x > 0, y > 0, both finite, and
 * its standard error from the residuals; NaN for both (DEM_EINVAL) with fewer than 3 pairs. */
int dem_sweep_loglog_slope(size_t n, const double *x, const double *y, double *slope, double *err);
/* D2min of one high-resolution cycle (frames gamma[k], d2min[k], the loop 0 -> Gamma -> -Gamma
 * -> 0*): *peak at the frame of the largest gamma (gamma = +Gamma, the first turning point),
 * *end at the last frame (0*). DEM_EINVAL (NaN) with fewer than 3 frames or non-finite values. */
int dem_sweep_hires_d2min(size_t n, const double *gamma, const double *d2min, double *peak,
                          double *end);

/* What the sweep needs of one job's analysis.h5. */
struct dem_sweep_job {
    double mu, gamma, seed;
    uint64_t n_frames;
    double phi_0, phi_f, phi_drift, cluster_late, dx2_late;
    double phi_drift_err;  /* the drift's standard error */
    double rate, rate_err; /* dphi/dt_w over frames fit_start .. T - 1, its standard error */
    uint64_t fit_start;    /* dem_sweep_window */
    int is_transient_cut;  /* fit_start is after the paper's transient (else the last half) */
    size_t gs_bins;
    double gs_width, gs_total, gs_over, *gs_count;
    double gs_total_nr, gs_over_nr, *gs_count_nr; /* without rattlers; NULL if not analysed */
    size_t n_lags;
    uint64_t *lag;
    double *msd;   /* time-averaged MSD after the transient, per lag */
    double *msd_n; /* the origins of each lag's mean (NULL: not in the file; every lag counts) */
    /* the cross-checks of Gamma_C (dem_sweep_job_aging, _msd_alpha, _d2min) */
    double aging_slope, aging_slope_err; /* d ln Dx2(1) / d ln t_w from fit_start */
    double msd_alpha, msd_alpha_err;     /* d ln Dr2 / d ln t over the long lags */
    size_t n_hires_used;                 /* hires cycles at or after fit_start */
    double d2min_peak, d2min_end;        /* their mean D2min at +Gamma and at 0* ... */
    double d2min_ratio, d2min_ratio_err; /* ... and the mean of end / peak, its standard error
                                          * over the cycles (NaN with one); all NaN if none */
};
/* The phi numbers of a job from its series phi[0 .. n - 1] (j->gamma set): phi_0, phi_f (as
 * dem_sweep_phi_final), fit_start and is_transient_cut (dem_sweep_window), rate and rate_err
 * (dem_sweep_slope from fit_start), phi_drift and phi_drift_err (the slope from
 * max(n / 2, fit_start), times the n - n/2 - 1 cycles of the last half). */
int dem_sweep_job_phi(size_t n, const double *phi, const struct dem_sweep_rules *r,
                      struct dem_sweep_job *j);
/* j->aging_slope, _err: dem_sweep_loglog_slope of dx2[t] against t over t = max(fit_start, 1)
 * .. n - 1, non-finite values skipped (dem_sweep_read_job passes /cycles/dx2_s15, Dx2(1)
 * smoothed over 15 cycles as in the paper's Fig. 2(c); NaN at the ends). */
int dem_sweep_job_aging(size_t n, const double *dx2, struct dem_sweep_job *j);
/* j->msd_alpha, _err: dem_sweep_loglog_slope of j->msd against j->lag over the lags
 * >= r->msd_lag_min with at least r->msd_min_origins origins (j->msd_n; all if NULL). */
int dem_sweep_job_msd_alpha(const struct dem_sweep_rules *r, struct dem_sweep_job *j);
/* j's D2min numbers from its n hires cycles (cycle[c], peak[c], end[c] of
 * dem_sweep_hires_d2min): those with cycle >= j->fit_start are used. */
int dem_sweep_job_d2min(size_t n, const uint64_t *cycle, const double *peak, const double *end,
                        struct dem_sweep_job *j);
int dem_sweep_read_job(const char *path, const struct dem_sweep_rules *r, struct dem_sweep_job *j,
                       char *errmsg, size_t size);
void dem_sweep_job_release(struct dem_sweep_job *j);

/* One (mu, Gamma) point, its seeds pooled: means of phi_0, phi_f, drift, clustering level,
 * dx2; stationary if every seed is (abs(drift) + stationary_z drift_err < stationary_drift);
 * phi_f_err the seeds' standard error of the mean (NaN with one seed); rate the mean of the
 * seeds' rates, rate_err their standard error of the mean (one seed: its fit's error);
 * fit_start the seeds' mean, is_transient_cut if every seed's is; G_s counts summed and the
 * tail estimated again: xi and xi_err from the maximum-likelihood estimator
 * (dem_vanhove_tail_ml, d_x >= 2), xi_lsq from the least-squares fit of 0.1.0 (for
 * comparison), xi_no_rattlers from G_s without rattlers (NaN if a job has none); the MSD at the
 * two lags averaged over seeds, msd_ratio = long / short. */
struct dem_sweep_point {
    double mu, gamma;
    size_t n_jobs;
    double phi_0, phi_f, phi_drift, cluster_late, dx2_late;
    int is_stationary, is_transient_cut;
    double xi, xi_err, gs_total;
    double msd_short, msd_long, msd_ratio;
    double xi_lsq, xi_no_rattlers, xi_no_rattlers_err;
    double phi_f_err, rate, rate_err, fit_start;
    /* the cross-checks of Gamma_C: aging_slope and msd_alpha the means over seeds (NaN if a
     * seed's is), their errors the seeds' standard error of the mean (one seed: its fit's);
     * the D2min numbers the means over the d2min_n_jobs seeds that have hires cycles after
     * fit_start (NaN if none), d2min_ratio_err their standard error (one such seed: its own
     * over its cycles) */
    double aging_slope, aging_slope_err, msd_alpha, msd_alpha_err;
    double d2min_peak, d2min_end, d2min_ratio, d2min_ratio_err;
    size_t d2min_n_jobs;
};
int dem_sweep_pool(size_t n, const struct dem_sweep_job *const *jobs,
                   const struct dem_sweep_rules *r, struct dem_sweep_point *p);

/* The state diagram at one mu, from its points in ascending Gamma:
 * gamma_opt  the Gamma of the largest phi_f (is_opt_at_edge: the first or last Gamma, i.e. no
 *            interior maximum was seen); opt_delta = its phi_f minus the larger of its
 *            neighbours', opt_drift the largest abs(phi_drift) of it and its neighbours,
 *            is_opt_stationary if opt_drift < stationary_fraction x opt_delta;
 * gamma_nc   the first Gamma above gamma_opt where the compaction rate after the transient
 *            falls from > 0 to <= 0, interpolated;
 * gamma_nc_phi0  the rule before issue 20: the first Gamma above gamma_opt where
 *            phi_f - phi_0 falls to <= 0, interpolated (phi_0: mean over the points);
 * gamma_c    the first Gamma where xi falls from above xi_crossover to at most it, interpolated;
 *            gamma_c_lo, gamma_c_hi the same for xi - xi_err and xi + xi_err (one standard
 *            error each way; NaN where that curve does not cross); gamma_c_no_rattlers from
 *            xi_no_rattlers;
 * gamma_ela  the largest Gamma such that it and every smaller one are caged (msd_ratio below
 *            caged_ratio); NaN when the smallest is not.
 * The bootstrap fields are NaN (is_boot 0) until dem_sweep_bootstrap. */
struct dem_sweep_state {
    double mu, phi_0, gamma_opt, gamma_nc, gamma_c, gamma_ela;
    double gamma_c_lo, gamma_c_hi, gamma_c_no_rattlers;
    double gamma_nc_phi0, opt_delta, opt_drift;
    /* seed bootstrap: percentiles 2.5, 16, 84, 97.5 over the replicates where the quantity
     * is defined, and the fraction of replicates where it is */
    double gamma_opt_p025, gamma_opt_p16, gamma_opt_p84, gamma_opt_p975, gamma_opt_defined;
    double gamma_nc_p025, gamma_nc_p16, gamma_nc_p84, gamma_nc_p975, gamma_nc_defined;
    /* the cross-checks of Gamma_C (issue 20): the first Gamma where the point's aging_slope
     * rises from below r->aging_slope to at least it, where msd_alpha rises to r->msd_alpha,
     * where d2min_ratio rises to r->d2min_ratio, interpolated; _lo and _hi the same crossing
     * for the value + and - its error (one standard error; rising curves: + crosses first) */
    double gamma_c_aging, gamma_c_aging_lo, gamma_c_aging_hi;
    double gamma_c_msd, gamma_c_msd_lo, gamma_c_msd_hi;
    double gamma_c_d2min, gamma_c_d2min_lo, gamma_c_d2min_hi;
    /* seed bootstrap of the four Gamma_C (xi: the drawn seeds' G_s counts summed, the tail
     * estimator again), as for gamma_opt */
    double gamma_c_p025, gamma_c_p16, gamma_c_p84, gamma_c_p975, gamma_c_defined;
    double gamma_c_aging_p025, gamma_c_aging_p16, gamma_c_aging_p84, gamma_c_aging_p975,
        gamma_c_aging_defined;
    double gamma_c_msd_p025, gamma_c_msd_p16, gamma_c_msd_p84, gamma_c_msd_p975,
        gamma_c_msd_defined;
    double gamma_c_d2min_p025, gamma_c_d2min_p16, gamma_c_d2min_p84, gamma_c_d2min_p975,
        gamma_c_d2min_defined;
    /* agreement (dem_sweep_agree): the common part [agree_lo, agree_hi] of the defined
     * estimates' intervals, how many are defined, and 1 if at least two are and their
     * intervals share a point, 0 if at least two are and they do not, -1 if fewer than two */
    double gamma_c_agree_lo, gamma_c_agree_hi;
    int gamma_c_n_defined, gamma_c_agree;
    size_t d2min_n_points; /* points with a D2min value (0: no hires cycle after the cut) */
    int is_opt_at_edge, is_opt_stationary;
    int is_boot;        /* 1 if the bootstrap ran: every point has at least 2 seeds */
    size_t n_seeds_min; /* the fewest seeds of a point */
};
int dem_sweep_state(size_t n, const struct dem_sweep_point *p, const struct dem_sweep_rules *r,
                    struct dem_sweep_state *s);
/* The seed bootstrap of gamma_opt, gamma_nc and the four Gamma_C at one mu (xi: the drawn
 * seeds' G_s counts summed and the tail estimator run again; the cross-checks: the drawn
 * seeds' means, D2min over those that have it): jobs holds the p[0].n_jobs jobs of
 * the first point, then those of the second, ...; each of r->boot_replicates replicates draws,
 * at every point, n_jobs of its jobs with replacement (dem_rng seeded with r->boot_seed, the
 * same stream at every mu), means their phi_f and rates and takes gamma_opt and gamma_nc as
 * dem_sweep_state does. With a point of one seed the bootstrap is not run (is_boot 0, NaN):
 * it could only return the point estimate. */
int dem_sweep_bootstrap(size_t n, const struct dem_sweep_point *p, const struct dem_sweep_job *jobs,
                        const struct dem_sweep_rules *r, struct dem_sweep_state *s);
/* The agreement of the four Gamma_C estimates of s (after dem_sweep_state and, if it is to
 * count, dem_sweep_bootstrap). Each defined estimate has an interval: with the bootstrap its
 * 68% percentiles [p16, p84], else its one-standard-error band [lo, hi]; a NaN end is
 * unbounded (that curve does not cross inside the grid), and the interval is widened to hold
 * the estimate itself. Sets gamma_c_n_defined, gamma_c_agree, gamma_c_agree_lo/hi. */
void dem_sweep_agree(struct dem_sweep_state *s);
/* sweep.h5 (points, state per mu, rules, the job directories) and sweep.csv (a row per point
 * with its mu's state), each written as PATH.tmp, fsync'ed and renamed. */
int dem_sweep_write(const char *path, const struct dem_sweep_point *p, size_t n_points,
                    const struct dem_sweep_state *s, size_t n_states,
                    const struct dem_sweep_rules *r, const char *const *job_dirs, size_t n_jobs,
                    char *errmsg, size_t size);
int dem_sweep_write_csv(const char *path, const struct dem_sweep_point *p, size_t n_points,
                        const struct dem_sweep_state *s, size_t n_states, char *errmsg,
                        size_t size);

#endif
