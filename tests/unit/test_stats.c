/* test_stats.c - VERIFICATION A6 (the 2D non-Gaussian parameter of Gaussian displacements is 0)
 * and A7 (memory function: 0 for i.i.d. steps, 1 for exact back-and-forth steps), on synthetic
 * displacements. */
#include <stdlib.h>

#include "check.h"
#include "dem.h"

static double gauss(struct dem_rng *g)
{
    double u = 1.0 - dem_rng_uniform(g), v = dem_rng_uniform(g); /* u in (0, 1] */
    return sqrt(-2.0 * log(u)) * cos(2.0 * DEM_PI * v);
}

int main(void)
{
    enum { N = 1000000 };
    double *ax = malloc(N * sizeof *ax), *ay = malloc(N * sizeof *ay);
    double *bx = malloc(N * sizeof *bx), *by = malloc(N * sizeof *by);
    CHECK(ax && ay && bx && by);
    if (!(ax && ay && bx && by))
        return CHECK_SUMMARY();
    struct dem_rng g;
    dem_rng_seed(&g, 2026);
    for (size_t i = 0; i < N; i++) {
        ax[i] = 0.3 * gauss(&g), ay[i] = 0.3 * gauss(&g);
        bx[i] = 0.3 * gauss(&g), by[i] = 0.3 * gauss(&g);
    }

    /* A6 */
    double a2 = 99.0;
    CHECK_EQ_INT(dem_stats_alpha2(N, ax, ay, NULL, &a2), 0);
    NOTE("A6 alpha_2 of %d Gaussian 2D displacements: %.5f (want 0 +- 0.01)", N, a2);
    CHECK_NEAR(a2, 0.0, 0.01);
    /* steps of one fixed length: <r^4> = <r^2>^2, alpha_2 = -1/2 */
    for (size_t i = 0; i < 1000; i++) {
        double t = 2.0 * DEM_PI * dem_rng_uniform(&g);
        bx[i] = 0.2 * cos(t), by[i] = 0.2 * sin(t);
    }
    CHECK_EQ_INT(dem_stats_alpha2(1000, bx, by, NULL, &a2), 0);
    NOTE("alpha_2 of fixed-length steps: %.15f (want -0.5)", a2);
    CHECK_NEAR(a2, -0.5, 1e-12);
    /* a heavy tail: a mixture of two widths is positive, (3 (1 + 9^2) / 2) / (2 * 5^2)... */
    for (size_t i = 0; i < N; i++)
        bx[i] = (i % 2 ? 3.0 : 1.0) * gauss(&g), by[i] = (i % 2 ? 3.0 : 1.0) * gauss(&g);
    CHECK_EQ_INT(dem_stats_alpha2(N, bx, by, NULL, &a2), 0);
    /* widths^2 1 and 9: <r^2> = 2 * 5, <r^4> = 8 * (1 + 81) / 2, alpha_2 = 328 / 200 - 1 */
    NOTE("alpha_2 of a 1:3 Gaussian mixture: %.4f (want %.4f)", a2, 328.0 / 200.0 - 1.0);
    CHECK_NEAR(a2, 328.0 / 200.0 - 1.0, 0.02);

    /* A7: i.i.d. steps */
    for (size_t i = 0; i < N; i++)
        bx[i] = 0.3 * gauss(&g), by[i] = 0.3 * gauss(&g);
    double m = 99.0;
    CHECK_EQ_INT(dem_stats_memory(N, ax, ay, bx, by, NULL, &m), 0);
    NOTE("A7 M of i.i.d. steps, N = %d: %.5f (want 0 +- 3/sqrt(N) = %.5f)", N, m,
         3.0 / sqrt((double)N));
    CHECK_NEAR(m, 0.0, 3.0 / sqrt((double)N));
    /* exact back-and-forth, and exact repetition */
    for (size_t i = 0; i < N; i++)
        bx[i] = -ax[i], by[i] = -ay[i];
    CHECK_EQ_INT(dem_stats_memory(N, ax, ay, bx, by, NULL, &m), 0);
    NOTE("A7 M of exact back-and-forth steps: %.17g (want 1)", m);
    CHECK_NEAR(m, 1.0, 1e-14);
    CHECK_EQ_INT(dem_stats_memory(N, ax, ay, ax, ay, NULL, &m), 0);
    CHECK_NEAR(m, -1.0, 1e-14);
    /* the mask: only the even disks go back and forth, the odd ones are excluded */
    uint8_t *inc = malloc(N);
    for (size_t i = 0; i < N; i++) {
        inc[i] = i % 2 == 0;
        bx[i] = i % 2 ? ax[i] : -ax[i], by[i] = i % 2 ? ay[i] : -ay[i];
    }
    CHECK_EQ_INT(dem_stats_memory(N, ax, ay, bx, by, inc, &m), 0);
    NOTE("A7 M over the included (back-and-forth) half: %.15f", m);
    CHECK_NEAR(m, 1.0, 1e-14);
    /* no motion is refused */
    for (size_t i = 0; i < N; i++)
        bx[i] = by[i] = 0.0;
    CHECK_EQ_INT(dem_stats_memory(N, ax, ay, bx, by, NULL, &m), DEM_EINVAL);
    free(inc);
    free(ax), free(ay), free(bx), free(by);
    return CHECK_SUMMARY();
}
