/* test_law.c - the model's derived constants (MODEL.md section 1) to 1e-12, and the law's
 * validation. The expected values are MODEL.md's literals, not recomputed here. */
#include "check.h"
#include "dem.h"

int main(void)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    const double tcol = dem_law_tcol(1.0, 0.5);
    CHECK_REL(tcol, 4.032100218200207, 1e-12);
    CHECK_REL(law.gamma_n, 0.3438144604795278, 1e-12);
    CHECK(law.gamma_t == law.gamma_n);
    CHECK_REL(law.dt, 0.048385202618402484, 1e-12);
    CHECK(law.kn == 1.0);
    CHECK_REL(law.kt, 0.2857142857142857, 1e-15);
    CHECK(law.mu == 0.3);
    /* t_col also satisfies the paper's form pi / sqrt(2 kn / m_S - gamma^2 / 4) */
    CHECK_REL(DEM_PI / sqrt(2.0 / DEM_PI - law.gamma_n * law.gamma_n / 4.0), tcol, 1e-12);
    /* inertial number I = 2e-4 at P = 4e-3: gammadot and the strain per step */
    const double gammadot = 2e-4 * sqrt(4e-3);
    CHECK_REL(gammadot, 1.2649110640673517e-05, 1e-12);
    CHECK_REL(gammadot * law.dt, 6.12029781291579e-07, 1e-12);
    CHECK_NEAR(4.0 * 0.05 / (gammadot * law.dt), 326782.0, 1.0);

    CHECK_EQ_INT(dem_law_check(&law), DEM_OK);
    struct dem_law bad = law;
    bad.mu = -0.1;
    CHECK_EQ_INT(dem_law_check(&bad), DEM_EINVAL);
    bad = law;
    bad.mu = NAN;
    CHECK_EQ_INT(dem_law_check(&bad), DEM_EINVAL);
    bad = law;
    bad.dt = 0.0;
    CHECK_EQ_INT(dem_law_check(&bad), DEM_EINVAL);
    bad = law;
    bad.kt = 0.0;
    CHECK_EQ_INT(dem_law_check(&bad), DEM_EINVAL);
    return CHECK_SUMMARY();
}
