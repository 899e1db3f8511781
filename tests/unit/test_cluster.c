/* test_cluster.c - VERIFICATION A9: on the contact network of a jammed packing, 5% of the disks
 * chosen at random have a clustering level far below that of a compact blob of the same size.
 * Also the contact finder against all pairs, the top-fraction selection and small exact cases.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"

/* the m disks nearest (minimum image) to disk c */
static void blob(const struct dem_system *s, size_t c, size_t m, uint8_t *lab)
{
    double *d = malloc(s->n * sizeof *d);
    for (size_t i = 0; i < s->n; i++) {
        double dx = s->x[i] - s->x[c], dy = s->y[i] - s->y[c];
        dem_box_min_image(&s->box, &dx, &dy);
        d[i] = -(dx * dx + dy * dy); /* largest first = nearest */
    }
    size_t k;
    dem_cluster_top(s->n, d, NULL, (double)m / (double)s->n, lab, &k);
    free(d);
}

static void test_a9(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.1);
    struct dem_system s;
    int rc = dem_pack_dense(&s, 2000, 0.86, 3, &law, 0.3);
    CHECK_EQ_INT(rc, 0);
    if (rc)
        return;
    const size_t n = s.n, m = n / 20;
    NOTE("A9 network: dem_pack_dense, %zu disks at phi 0.86, %.2f contacts per disk", n,
         2.0 * (double)dem_observe_n_contacts(&s) / (double)n);
    uint8_t *lab = calloc(n, 1);
    double level, level_blob = 0.0, level_rand = 0.0, worst_rand = 0.0;
    size_t largest;
    struct dem_rng rng;
    dem_rng_seed(&rng, 99);
    double *u = malloc(n * sizeof *u);
    enum { DRAWS = 20 };
    for (int k = 0; k < DRAWS; k++) {
        for (size_t i = 0; i < n; i++)
            u[i] = dem_rng_uniform(&rng);
        size_t nl;
        CHECK_EQ_INT(dem_cluster_top(n, u, NULL, 0.05, lab, &nl), 0);
        CHECK_EQ_INT(nl, m);
        CHECK_EQ_INT(dem_cluster_level(n, s.x, s.y, s.r, &s.box, lab, &level, &largest), 0);
        level_rand += level / DRAWS;
        worst_rand = fmax(worst_rand, level);
        blob(&s, (size_t)k * 97 % n, m, lab);
        CHECK_EQ_INT(dem_cluster_level(n, s.x, s.y, s.r, &s.box, lab, &level, &largest), 0);
        level_blob += level / DRAWS;
    }
    NOTE("A9 packing of %zu disks (phi 0.86), %zu labelled: random 5%% level %.4f (max of %d "
         "draws %.4f), compact blob %.4f",
         n, m, level_rand, DRAWS, worst_rand, level_blob);
    CHECK(level_blob > 0.9);
    CHECK(worst_rand < 0.2);
    CHECK(level_rand < level_blob / 5.0);
    free(u);
    free(lab);
    dem_system_release(&s);
}

/* the binned contact finder returns exactly the pairs with r_ij < R_i + R_j */
static void test_contacts(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.1);
    struct dem_system s;
    if (dem_pack_dense(&s, 600, 0.84, 4, &law, 0.3))
        return;
    struct dem_pairs p;
    CHECK_EQ_INT(dem_cluster_contacts(s.n, s.x, s.y, s.r, &p), 0);
    size_t brute = 0, found = 0;
    for (size_t i = 0; i < s.n; i++)
        for (size_t j = i + 1; j < s.n; j++) {
            const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], rr = s.r[i] + s.r[j];
            brute += dx * dx + dy * dy < rr * rr;
        }
    for (size_t k = 0; k < p.n; k++) {
        const size_t i = p.i[k], j = p.j[k];
        const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], rr = s.r[i] + s.r[j];
        found += i < j && dx * dx + dy * dy < rr * rr;
    }
    NOTE("contacts of 600 disks (open geometry): %zu binned, %zu by all pairs", p.n, brute);
    CHECK_EQ_INT(p.n, brute);
    CHECK_EQ_INT(found, brute);
    CHECK(brute > s.n / 2);
    dem_cluster_pairs_release(&p);
    dem_system_release(&s);
}

static void test_small(void)
{
    /* a chain of 4 touching disks and 2 far away: level 4/6 with all labelled */
    const double x[6] = {0, 1.9, 3.8, 5.7, 50, 60}, y[6] = {0, 0, 0, 0, 0, 0};
    const double r[6] = {1, 1, 1, 1, 1, 1};
    uint8_t lab[6] = {1, 1, 1, 1, 1, 1};
    double level;
    size_t largest;
    CHECK_EQ_INT(dem_cluster_level(6, x, y, r, NULL, lab, &level, &largest), 0);
    CHECK_EQ_INT(largest, 4);
    CHECK_NEAR(level, 4.0 / 6.0, 1e-15);
    /* unlabelling disk 1 breaks the chain: {0}, {2, 3}, {4}, {5} */
    lab[1] = 0;
    CHECK_EQ_INT(dem_cluster_level(6, x, y, r, NULL, lab, &level, &largest), 0);
    CHECK_NEAR(level, 2.0 / 5.0, 1e-15);
    /* exactly touching (r_ij = R_i + R_j) is not a contact */
    const double xt[2] = {0, 2}, yt[2] = {0, 0};
    uint8_t lt[2] = {1, 1};
    CHECK_EQ_INT(dem_cluster_level(2, xt, yt, r, NULL, lt, &level, &largest), 0);
    CHECK_EQ_INT(largest, 1);
    /* minimum image: two disks at the two ends of a periodic box touch */
    const struct dem_box box = {0, 0, 10, 10};
    const double xp[2] = {0.5, 9.6};
    CHECK_EQ_INT(dem_cluster_level(2, xp, yt, r, &box, lt, &level, &largest), 0);
    CHECK_EQ_INT(largest, 2);
    memset(lab, 0, sizeof lab);
    CHECK_EQ_INT(dem_cluster_level(6, x, y, r, NULL, lab, &level, &largest), DEM_EINVAL);
    /* top fraction: round(f m), ties by index, excluded and non-finite values skipped */
    const double v[8] = {5, 7, 7, 1, NAN, 9, 3, 7};
    const uint8_t inc[8] = {1, 1, 1, 1, 1, 0, 1, 1};
    uint8_t out[8];
    size_t k;
    CHECK_EQ_INT(dem_cluster_top(8, v, inc, 0.3, out, &k), 0); /* m = 6 finite, round(1.8) = 2 */
    CHECK_EQ_INT(k, 2);
    CHECK(out[1] && out[2] && !out[7] && !out[5]);
    CHECK_EQ_INT(dem_cluster_top(8, v, inc, 0.01, out, &k), 0); /* at least one */
    CHECK_EQ_INT(k, 1);
    CHECK(out[1]);
    CHECK_EQ_INT(dem_cluster_top(8, v, inc, 0.0, out, &k), DEM_EINVAL);
}

int main(void)
{
    test_a9();
    test_contacts();
    test_small();
    return CHECK_SUMMARY();
}
