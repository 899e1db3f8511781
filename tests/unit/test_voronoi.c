/* test_voronoi.c - VERIFICATION A1-A4: the radical (Laguerre) Voronoi tessellation.
 * A1 the cells of a periodic bidisperse packing tile the box (random sequential adsorption,
 *    and a dense DEM packing with overlaps), and agree with an independent search (the
 *    open tessellation of the 3 x 3 tiled copy, no cutoff logic involved);
 * A2 four disks at the quarter points of a unit periodic square: four cells of area 1/4;
 * A3 hexagonal crystal at contact: phi_i = pi / (2 sqrt 3); square lattice: pi / 4; an open
 *    hexagonal patch: the same inside, unbounded cells on the hull;
 * A4 a touching pair of different sizes: the edge between them lies on the line through the
 *    contact point perpendicular to the centre line, and contains the contact point. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"

static double max_abs_dev(const double *a, size_t n, double want)
{
    double m = 0.0;
    for (size_t i = 0; i < n; i++)
        m = fmax(m, fabs(a[i] - want));
    return m;
}

/* RSA of n disks (half small R = 1, half large R = 1.4) into a periodic L x L box. */
static size_t rsa(size_t n, double L, uint64_t seed, double *x, double *y, double *r)
{
    struct dem_rng g;
    dem_rng_seed(&g, seed);
    struct dem_box box = {0.0, 0.0, L, L};
    size_t placed = 0;
    for (long tries = 0; placed < n && tries < 10000000L; tries++) {
        double xi = L * dem_rng_uniform(&g), yi = L * dem_rng_uniform(&g);
        double ri = placed % 2 ? DEM_R_LARGE : DEM_R_SMALL;
        int ok = 1;
        for (size_t j = 0; j < placed && ok; j++) {
            double dx = x[j] - xi, dy = y[j] - yi;
            dem_box_min_image(&box, &dx, &dy);
            ok = dx * dx + dy * dy > (ri + r[j]) * (ri + r[j]);
        }
        if (ok) {
            x[placed] = xi, y[placed] = yi, r[placed] = ri;
            placed++;
        }
    }
    return placed;
}

static void test_a1_rsa(void)
{
    enum { N = 300 };
    const double L = 60.0;
    double x[N], y[N], r[N], area[N], phi[N];
    size_t n = rsa(N, L, 11, x, y, r);
    CHECK_EQ_INT(n, N);
    struct dem_box box = {0.0, 0.0, L, L};
    CHECK_EQ_INT(dem_voronoi_areas(n, x, y, r, &box, 1, area), 0);
    double sum = 0.0, pmin = 1.0, pmax = 0.0, phi_glob = 0.0;
    for (size_t i = 0; i < n; i++) {
        sum += area[i];
        phi_glob += DEM_PI * r[i] * r[i];
    }
    dem_voronoi_local_phi(n, r, area, phi);
    int n_bad = 0;
    for (size_t i = 0; i < n; i++) {
        pmin = fmin(pmin, phi[i]);
        pmax = fmax(pmax, phi[i]);
        n_bad += !(phi[i] > 0.0 && phi[i] < 1.0); /* a disk lies inside its own cell */
    }
    NOTE("A1 RSA n=%zu phi=%.4f: sum of areas / box area - 1 = %.3g, phi_i in [%.4f, %.4f]", n,
         phi_glob / (L * L), sum / (L * L) - 1.0, pmin, pmax);
    CHECK_REL(sum, L * L, 1e-12);
    CHECK_EQ_INT(n_bad, 0);

    /* independent neighbour search: the central copy of the 3 x 3 tiled open set */
    double *tx = malloc(9 * n * sizeof *tx), *ty = malloc(9 * n * sizeof *ty);
    double *tr = malloc(9 * n * sizeof *tr), *ta = malloc(9 * n * sizeof *ta);
    CHECK(tx && ty && tr && ta);
    if (!(tx && ty && tr && ta))
        return;
    size_t k = 0;
    for (int a = -1; a <= 1; a++)
        for (int b = -1; b <= 1; b++)
            for (size_t i = 0; i < n; i++, k++)
                tx[k] = x[i] + a * L, ty[k] = y[i] + b * L, tr[k] = r[i];
    CHECK_EQ_INT(dem_voronoi_areas(9 * n, tx, ty, tr, NULL, 0, ta), 0);
    double dev = 0.0;
    for (size_t i = 0; i < n; i++) /* central copy: a = 0, b = 0 is block 4 */
        dev = fmax(dev, fabs(ta[4 * n + i] - area[i]) / area[i]);
    NOTE("A1 periodic vs tiled open tessellation: max relative area difference %.3g", dev);
    CHECK(dev < 1e-10);
    free(tx), free(ty), free(tr), free(ta);
}

static void test_a1_dense(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    struct dem_system s;
    int rc = dem_pack_dense(&s, 400, 0.86, 3, &law, 0.3);
    CHECK_EQ_INT(rc, DEM_OK);
    if (rc)
        return;
    double *area = malloc(s.n * sizeof *area);
    CHECK_EQ_INT(dem_voronoi_areas(s.n, s.x, s.y, s.r, &s.box, 1, area), 0);
    double sum = 0.0, amin = 1e300;
    for (size_t i = 0; i < s.n; i++) {
        sum += area[i];
        amin = fmin(amin, area[i]);
    }
    const double box_area = s.box.lx * s.box.ly;
    NOTE("A1 dense DEM packing n=%zu phi=0.86: sum of areas / box area - 1 = %.3g, min area %.4f",
         s.n, sum / box_area - 1.0, amin);
    CHECK_REL(sum, box_area, 1e-12);
    CHECK(amin > 0.0);
    /* how often the first cutoff was not enough (the regrowth path) */
    struct dem_voronoi v;
    CHECK_EQ_INT(dem_voronoi_init(&v, s.n, s.x, s.y, s.r, &s.box, 1), 0);
    const double rc0 = 2.0 * v.r_max + 3.0 * v.spacing;
    size_t n_grown = 0, n_differ = 0;
    for (size_t i = 0; i < s.n; i++) {
        double a = -2.0;
        n_differ += dem_voronoi_cell(&v, i, &a) != 0 || a != area[i];
        n_grown += v.rc_used > rc0;
    }
    CHECK_EQ_INT(n_differ, 0);
    NOTE("A1 dense: %zu of %zu cells needed a cutoff beyond the first (%.3f)", n_grown, s.n, rc0);
    dem_voronoi_release(&v);
    free(area);
    dem_system_release(&s);
}

static void test_a2(void)
{
    double x[4] = {0.25, 0.75, 0.25, 0.75}, y[4] = {0.25, 0.25, 0.75, 0.75};
    double r[4] = {0.1, 0.1, 0.1, 0.1}, area[4];
    struct dem_box box = {0.0, 0.0, 1.0, 1.0};
    CHECK_EQ_INT(dem_voronoi_areas(4, x, y, r, &box, 1, area), 0);
    double dev = max_abs_dev(area, 4, 0.25);
    NOTE("A2 areas %.15f %.15f %.15f %.15f, max |area - 0.25| = %.3g", area[0], area[1], area[2],
         area[3], dev);
    CHECK(dev < 1e-14);
    /* the same with the box shifted and a disk given outside it (wrapping) */
    struct dem_box box2 = {-3.0, 5.0, 1.0, 1.0};
    double x2[4] = {0.25 - 3.0 + 7.0, 0.75 - 3.0, 0.25 - 3.0, 0.75 - 3.0 - 2.0};
    double y2[4] = {0.25 + 5.0, 0.25 + 5.0 - 1.0, 0.75 + 5.0, 0.75 + 5.0};
    CHECK_EQ_INT(dem_voronoi_areas(4, x2, y2, r, &box2, 1, area), 0);
    CHECK(max_abs_dev(area, 4, 0.25) < 1e-13);
}

static void test_a3(void)
{
    enum { NX = 6, NY = 6, N = NX * NY };
    double x[N], y[N], r[N], area[N], phi[N];
    const double h = sqrt(3.0) / 2.0;
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            int k = j * NX + i;
            x[k] = i + 0.5 * (j % 2) + 0.1, y[k] = j * h + 0.05, r[k] = 0.5;
        }
    struct dem_box box = {0.0, 0.0, NX, NY * h};
    CHECK_EQ_INT(dem_voronoi_areas(N, x, y, r, &box, 1, area), 0);
    dem_voronoi_local_phi(N, r, area, phi);
    const double want_hex = DEM_PI / (2.0 * sqrt(3.0));
    double dev = max_abs_dev(phi, N, want_hex);
    NOTE("A3 hexagonal crystal: phi_0 = %.9f, want pi/(2 sqrt 3) = %.9f, max dev %.3g", phi[0],
         want_hex, dev);
    CHECK(dev < 1e-12);
    CHECK_NEAR(want_hex, 0.906900, 5e-7);

    /* square lattice, 5 x 5 */
    enum { M = 25 };
    double sx[M], sy[M], sr[M], sa[M], sp[M];
    for (int k = 0; k < M; k++)
        sx[k] = k % 5 + 0.5, sy[k] = k / 5 + 0.5, sr[k] = 0.5;
    struct dem_box sbox = {0.0, 0.0, 5.0, 5.0};
    CHECK_EQ_INT(dem_voronoi_areas(M, sx, sy, sr, &sbox, 1, sa), 0);
    dem_voronoi_local_phi(M, sr, sa, sp);
    dev = max_abs_dev(sp, M, DEM_PI / 4.0);
    NOTE("A3 square lattice: phi_0 = %.9f, want pi/4 = %.9f, max dev %.3g", sp[0], DEM_PI / 4.0,
         dev);
    CHECK(dev < 1e-12);

    /* open hexagonal patch (the shear cell's case: the outer layer bounds the inner cells) */
    enum { P = 8 * 8 };
    double px[P], py[P], pr[P], pa[P];
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 8; i++) {
            int k = j * 8 + i;
            px[k] = i + 0.5 * (j % 2), py[k] = j * h, pr[k] = 0.5;
        }
    CHECK_EQ_INT(dem_voronoi_areas(P, px, py, pr, NULL, 0, pa), 0);
    int n_inner_bad = 0, n_hull_unb = 0, n_hull = 0;
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 8; i++) {
            int k = j * 8 + i;
            /* rows 0 and 7, and the outermost disk of each row, are on the hull */
            int is_hull = j == 0 || j == 7 || i == 0 || i == 7;
            if (is_hull) {
                n_hull++;
                n_hull_unb += pa[k] == DEM_VORONOI_UNBOUNDED;
            } else {
                n_inner_bad += !(fabs(pa[k] - h) < 1e-12);
            }
        }
    NOTE("A3 open 8x8 hexagonal patch: %d of %d edge disks unbounded, %d inner cells off",
         n_hull_unb, n_hull, n_inner_bad);
    CHECK_EQ_INT(n_inner_bad, 0);
    /* the hull of this patch: all of rows 0 and 7, and on the other rows the end disks that
     * stick out (i = 0 on even rows, i = 7 on odd rows) */
    CHECK_EQ_INT(n_hull_unb, 8 + 8 + 6);
}

/* The edge of cell i labelled j: its two end points, or 0 if there is none. */
static int edge_of(const struct dem_voronoi *v, long j, double e[4])
{
    for (size_t k = 0; k < v->nv; k++)
        if (v->nbr[k] == j) {
            size_t k1 = k + 1 == v->nv ? 0 : k + 1;
            e[0] = v->vx[k], e[1] = v->vy[k], e[2] = v->vx[k1], e[3] = v->vy[k1];
            return 1;
        }
    return 0;
}

static void test_a4(void)
{
    const double r1 = DEM_R_SMALL, r2 = DEM_R_LARGE, theta = 0.7;
    const double ux = cos(theta), uy = sin(theta);
    double x[2] = {9.3, 9.3 + (r1 + r2) * ux}, y[2] = {8.1, 8.1 + (r1 + r2) * uy};
    double r[2] = {r1, r2};
    const double cx = x[0] + r1 * ux, cy = y[0] + r1 * uy; /* contact point */
    struct dem_box box = {0.0, 0.0, 20.0, 20.0};
    struct dem_voronoi v;
    CHECK_EQ_INT(dem_voronoi_init(&v, 2, x, y, r, &box, 1), 0);
    for (size_t i = 0; i < 2; i++) {
        double area, e[4];
        CHECK_EQ_INT(dem_voronoi_cell(&v, i, &area), 0);
        CHECK(area > 0.0);
        int has = edge_of(&v, 1 - (long)i, e);
        CHECK(has);
        if (!has)
            continue;
        /* both ends on the radical line: (p - contact) . u = 0 */
        double s0 = (e[0] - cx) * ux + (e[1] - cy) * uy, s1 = (e[2] - cx) * ux + (e[3] - cy) * uy;
        /* the contact point between the ends: opposite signs along the line */
        double t0 = -(e[0] - cx) * uy + (e[1] - cy) * ux, t1 = -(e[2] - cx) * uy + (e[3] - cy) * ux;
        NOTE("A4 cell %zu: edge ends off the radical line by %.3g, %.3g; along it %.4f, %.4f", i,
             s0, s1, t0, t1);
        CHECK(fabs(s0) < 1e-12 && fabs(s1) < 1e-12);
        CHECK(t0 * t1 < 0.0);
    }
    double a0, a1;
    CHECK_EQ_INT(dem_voronoi_cell(&v, 0, &a0), 0);
    CHECK_EQ_INT(dem_voronoi_cell(&v, 1, &a1), 0);
    CHECK_REL(a0 + a1, 400.0, 1e-12);
    dem_voronoi_release(&v);

    /* open pair: both cells unbounded, the edge still on the radical line */
    CHECK_EQ_INT(dem_voronoi_init(&v, 2, x, y, r, NULL, 0), 0);
    double a, e[4];
    CHECK_EQ_INT(dem_voronoi_cell(&v, 0, &a), 0);
    CHECK(a == DEM_VORONOI_UNBOUNDED);
    CHECK(edge_of(&v, 1, e) && fabs((e[0] - cx) * ux + (e[1] - cy) * uy) < 1e-9);
    dem_voronoi_release(&v);
}

static void test_invalid(void)
{
    double x[1] = {0.0}, y[1] = {0.0}, r[1] = {-1.0}, a[1];
    struct dem_box box = {0.0, 0.0, 1.0, 1.0}, bad = {0.0, 0.0, 0.0, 1.0};
    CHECK_EQ_INT(dem_voronoi_areas(1, x, y, r, &box, 1, a), DEM_EINVAL);
    r[0] = 0.1;
    CHECK_EQ_INT(dem_voronoi_areas(1, x, y, r, &bad, 1, a), DEM_EINVAL);
    CHECK_EQ_INT(dem_voronoi_areas(0, x, y, r, &box, 1, a), DEM_EINVAL);
    CHECK_EQ_INT(dem_voronoi_areas(1, x, y, r, &box, 1, a), 0);
    NOTE("single disk in a unit periodic box: area %.15f", a[0]);
    CHECK_NEAR(a[0], 1.0, 1e-14);
}

int main(void)
{
    test_a1_rsa();
    test_a1_dense();
    test_a2();
    test_a3();
    test_a4();
    test_invalid();
    return CHECK_SUMMARY();
}
