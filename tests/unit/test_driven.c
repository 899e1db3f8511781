/* test_driven.c - driven (boundary) particles: they are not integrated (they stay where they
 * are put, whatever force they feel), two driven disks never interact even when they overlap
 * (and are not in the neighbour list), and a mobile disk against a driven one feels the
 * effective mass of the mobile disk alone (a head-on collision with a driven wall of the same
 * size gives the restitution of a disk against an infinite mass). */
#include <string.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"

int main(void)
{
    struct dem_system s;
    CHECK_EQ_INT(dem_system_init(&s, 4), DEM_OK);
    dem_law_paper(&s.law, 0.5);
    s.box = (struct dem_box){0.0, 0.0, 60.0, 60.0};
    /* 0 and 1: driven and overlapping; 2: mobile, approaching 3 (driven) head-on */
    const double x0[4] = {10.0, 11.5, 30.0, 32.0 + 1e-6};
    for (int i = 0; i < 4; i++) {
        s.x[i] = x0[i];
        s.y[i] = 20.0;
        s.r[i] = 1.0;
    }
    s.is_driven[0] = s.is_driven[1] = s.is_driven[3] = 1;
    s.vx[0] = 0.3; /* a driven velocity: the integrator must not move it (its driver would) */
    const double v0 = 1e-3;
    s.vx[2] = v0;
    CHECK_EQ_INT(dem_system_setup(&s, 0.3), DEM_OK);
    /* the driven pair is not listed; the mobile-driven pair is */
    int listed01 = 0, listed23 = 0;
    for (uint32_t i = 0; i < s.n; i++)
        DEM_NL_ROW(&s.nl, i, k)
        {
            listed01 |= i == 0 && s.nl.j[k] == 1;
            listed23 |= i == 2 && s.nl.j[k] == 3;
        }
    CHECK(!listed01);
    CHECK(listed23);
    CHECK(s.fx[0] == 0.0 && s.fx[1] == 0.0 && s.tq[0] == 0.0);

    double v_after = 0.0;
    int touched = 0;
    for (int k = 0; k < 4000; k++) {
        CHECK_EQ_INT(dem_system_step(&s), DEM_OK);
        touched |= s.fx[3] != 0.0;
        v_after = s.vx[2];
    }
    CHECK(touched);
    CHECK(s.x[0] == x0[0] && s.x[1] == x0[1] && s.x[3] == x0[3] && s.vx[0] == 0.3);
    CHECK(s.fx[0] == 0.0 && s.fy[1] == 0.0);
    /* against an infinite mass the effective mass is m, not m/2: the damping rate gamma stays,
     * the frequency drops, so e = exp(-gamma t_c' / 2) with t_c' = pi / sqrt(kn / m - g^2 / 4)
     * (0.5 would mean m_eff = m/2, i.e. the wall treated as a free disk) */
    const double m = DEM_PI, g = s.law.gamma_n;
    const double tc = DEM_PI / sqrt(s.law.kn / m - g * g / 4.0);
    const double e_wall = exp(-g * tc / 2.0);
    NOTE("restitution against a driven disk %.5f, analytic for an infinite mass %.5f "
         "(a free partner would give 0.5)",
         -v_after / v0, e_wall);
    CHECK_NEAR(-v_after / v0, e_wall, 0.005);
    dem_system_release(&s);
    return CHECK_SUMMARY();
}
