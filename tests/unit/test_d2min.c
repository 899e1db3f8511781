/* test_d2min.c - VERIFICATION A5: D2min of an affine deformation plus translation is 0, for the
 * paper's contact-based definition (displacements relative to the cell's affine deformation)
 * and for the Falk-Langer best fit (any affine field), on the contact network of a dense DEM
 * packing. Also the exact values for one disk moved inside a hexagonal crystal. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"

/* the touching pairs of a dense packing, as a pair list */
static size_t contacts(const struct dem_system *s, uint32_t **pi, uint32_t **pj)
{
    size_t m = 0;
    *pi = malloc((s->nl.n_pairs + 1) * sizeof **pi);
    *pj = malloc((s->nl.n_pairs + 1) * sizeof **pj);
    for (size_t i = 0; i < s->n; i++)
        DEM_NL_ROW(&s->nl, i, k)
    if (s->nl.is_touching[k]) {
        (*pi)[m] = (uint32_t)i;
        (*pj)[m] = s->nl.j[k];
        m++;
    }
    return m;
}

static void test_a5(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    struct dem_system s;
    int rc = dem_pack_dense(&s, 400, 0.86, 5, &law, 0.3);
    CHECK_EQ_INT(rc, DEM_OK);
    if (rc)
        return;
    uint32_t *pi, *pj;
    size_t np = contacts(&s, &pi, &pj);
    NOTE("A5 dense packing: %zu disks, %zu contacts", s.n, np);
    CHECK(np > s.n);
    size_t n = s.n;
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y), *d2 = malloc(n * sizeof *d2);
    /* the shear cell's deformation (gamma = 0.07, H/H0 = 1.1) plus a translation; positions
     * about the box centre as the shear cell has them */
    const double g = 0.07, h = 1.1, tx = 0.31, ty = -0.22;
    const double F[4] = {1.0, g * h, 0.0, h};
    double *x0 = malloc(n * sizeof *x0), *y0 = malloc(n * sizeof *y0);
    for (size_t i = 0; i < n; i++) {
        x0[i] = s.x[i] - (s.box.xlo + 0.5 * s.box.lx);
        y0[i] = s.y[i] - (s.box.ylo + 0.5 * s.box.ly);
        x[i] = F[0] * x0[i] + F[1] * y0[i] + tx;
        y[i] = F[2] * x0[i] + F[3] * y0[i] + ty;
    }
    double mean = -1.0, mean_raw = -1.0;
    size_t used = 0;
    CHECK_EQ_INT(dem_d2min_contact(n, x0, y0, x, y, F, np, pi, pj, NULL, d2, &mean, &used), 0);
    NOTE("A5 contact-based D2min, cell affine map + translation: %.3g over %zu disks", mean, used);
    CHECK(mean >= 0.0 && mean <= 1e-20);
    /* without removing the affine map it is not zero: the definition matters */
    CHECK_EQ_INT(dem_d2min_contact(n, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean_raw, NULL),
                 0);
    NOTE("A5 same, affine map not removed: %.3g (the paper's formula taken literally)", mean_raw);
    CHECK(mean_raw > 1e-4);
    /* a pure translation needs no map */
    for (size_t i = 0; i < n; i++)
        x[i] = x0[i] + tx, y[i] = y0[i] + ty;
    CHECK_EQ_INT(dem_d2min_contact(n, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean, NULL), 0);
    NOTE("A5 contact-based D2min, translation only: %.3g", mean);
    CHECK(mean <= 1e-20);

    /* Falk-Langer: any affine field, here a general gradient */
    const double E[4] = {1.03, 0.11, -0.05, 0.97};
    for (size_t i = 0; i < n; i++) {
        x[i] = E[0] * x0[i] + E[1] * y0[i] + tx;
        y[i] = E[2] * x0[i] + E[3] * y0[i] + ty;
    }
    CHECK_EQ_INT(dem_d2min_falk_langer(n, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean, &used),
                 0);
    NOTE("A5 Falk-Langer D2min, general affine field + translation: %.3g over %zu disks", mean,
         used);
    CHECK(mean >= 0.0 && mean <= 1e-20);
    CHECK(used > n / 2);

    /* a non-affine field is not zero: random kicks of size 0.01 */
    struct dem_rng rg;
    dem_rng_seed(&rg, 4);
    for (size_t i = 0; i < n; i++) {
        x[i] += 0.01 * (dem_rng_uniform(&rg) - 0.5);
        y[i] += 0.01 * (dem_rng_uniform(&rg) - 0.5);
    }
    CHECK_EQ_INT(dem_d2min_falk_langer(n, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean, NULL),
                 0);
    NOTE("Falk-Langer D2min with random kicks of 0.01: %.3g", mean);
    CHECK(mean > 1e-6);

    /* a bad contact index is refused */
    uint32_t bad = (uint32_t)n;
    CHECK_EQ_INT(dem_d2min_contact(n, x0, y0, x, y, NULL, 1, &bad, pj, NULL, d2, &mean, NULL),
                 DEM_EINVAL);
    free(x), free(y), free(x0), free(y0), free(d2), free(pi), free(pj);
    dem_system_release(&s);
}

/* One disk moved by delta in an open hexagonal patch (contacts: pairs at distance 1): the
 * contact-based d of the moved disk is delta, of each of its 6 neighbours -delta / 6. */
static void test_one_moved(void)
{
    enum { K = 7, N = K * K };
    const double hh = sqrt(3.0) / 2.0, dlx = 0.003, dly = -0.004;
    double x0[N], y0[N], x[N], y[N], d2[N];
    uint32_t pi[3 * N], pj[3 * N];
    size_t np = 0;
    for (int j = 0; j < K; j++)
        for (int i = 0; i < K; i++) {
            int k = j * K + i;
            x0[k] = i + 0.5 * (j % 2), y0[k] = j * hh;
        }
    for (size_t a = 0; a < N; a++)
        for (size_t b = a + 1; b < N; b++)
            if (fabs(hypot(x0[b] - x0[a], y0[b] - y0[a]) - 1.0) < 1e-9)
                pi[np] = (uint32_t)a, pj[np] = (uint32_t)b, np++;
    const size_t c = 3 * K + 3; /* a central disk */
    memcpy(x, x0, sizeof x);
    memcpy(y, y0, sizeof y);
    x[c] += dlx, y[c] += dly;
    const double dd = dlx * dlx + dly * dly;
    double mean;
    size_t used;
    CHECK_EQ_INT(dem_d2min_contact(N, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean, &used), 0);
    NOTE("one disk moved in a hexagonal patch: d2 = %.6g (want %.6g), neighbour %.6g (want %.6g)",
         d2[c], dd, d2[c + 1], dd / 36.0);
    CHECK_REL(d2[c], dd, 1e-9);
    CHECK_REL(d2[c + 1], dd / 36.0, 1e-9);
    CHECK_EQ_INT(used, N);
    CHECK_REL(mean, (dd + 6.0 * dd / 36.0) / N, 1e-9);
    CHECK_EQ_INT(dem_d2min_falk_langer(N, x0, y0, x, y, NULL, np, pi, pj, NULL, d2, &mean, NULL),
                 0);
    NOTE("Falk-Langer d2 of the moved disk %.6g (want %.6g)", d2[c], dd);
    CHECK_REL(d2[c], dd, 1e-9);
}

int main(void)
{
    test_a5();
    test_one_moved();
    return CHECK_SUMMARY();
}
