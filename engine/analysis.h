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

#endif
