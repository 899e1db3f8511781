/* analysis.h - the analysis part of libdemq-engine (MODEL.md section 6): pure functions on
 * arrays of positions, radii and displacements. Like the rest of the engine they never print
 * and never exit: they return 0 or a negative DEM_E* code (dem.h).
 *
 * Radical (Laguerre) Voronoi tessellation (voronoi.c). The cell of disk i is the set of points
 * p whose power distance |p - x_i|^2 - R_i^2 is the smallest over all disks (and, in a periodic
 * box, all their images). For two disk sizes this is the correct generalisation of the Voronoi
 * cell: the boundary between two touching disks passes through their contact point, and the
 * cells tile the plane. The local packing fraction is phi_i = pi R_i^2 / V_i.
 */
#ifndef DEM_ANALYSIS_H
#define DEM_ANALYSIS_H

#include <stddef.h>
#include <stdint.h>

#include "dem.h"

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

#endif
