/* test_jam.c - jammed packings (VERIFICATION J1-J3) at a size CI affords, determinism per
 * seed, the packing file round trip, and parameter checks.
 *   J1: a relaxed static packing satisfies the Love identity, sum_c F . del = 2 P A, to 1e-8,
 *       and is torque-balanced: its stress is symmetric to 1e-6 P. (With the centre-to-centre
 *       branch vectors del of the Love-Weber sum, sigma_xy - sigma_yx equals sum_c delta_c t_c
 *       / A, not 0, because the model puts each tangential force R_i and R_j from the two
 *       centres, delta apart; symmetry holds for branch vectors (R_i + R_j) n, so that is what
 *       is checked, and the del form is checked against sum delta t / A.)
 *   J2: mu = 0 at P -> 0: the non-rattlers have N_c >= 2 N' - 1 contacts (isostatic + 1).
 *   J3: mu > 0, static: Z >= 3 over non-rattlers.
 * Forces and the Love sum are recomputed here from positions and springs, not taken from the
 * engine's virial. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"

struct sums {
    double f_dot_del;    /* sum_c F . del */
    double cross_del;    /* sum_c (del x F): sigma_yx - sigma_xy times A, with del */
    double cross_branch; /* the same with branch (R_i + R_j) n */
    double delta_t;      /* sum_c delta_c t_c */
    double scale;        /* sum_c |F| |del|, for relative checks */
};

static void contact_sums(const struct dem_system *s, struct sums *out)
{
    memset(out, 0, sizeof *out);
    for (uint32_t i = 0; i < s->n; i++)
        DEM_NL_ROW(&s->nl, i, k)
        {
            if (!s->nl.is_touching[k])
                continue;
            uint32_t j = s->nl.j[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
            dem_box_min_image(&s->box, &dx, &dy);
            double r = sqrt(dx * dx + dy * dy), delta = s->r[i] + s->r[j] - r;
            /* disks at rest: no damping; the spring carries the tangential force */
            double fx = s->law.kn * delta / r * dx - s->law.kt * s->nl.sx[k];
            double fy = s->law.kn * delta / r * dy - s->law.kt * s->nl.sy[k];
            double b = (s->r[i] + s->r[j]) / r;
            double t = (dx * fy - dy * fx) / r;
            out->f_dot_del += fx * dx + fy * dy;
            out->cross_del += dx * fy - dy * fx;
            out->cross_branch += b * (dx * fy - dy * fx);
            out->delta_t += delta * t;
            out->scale += hypot(fx, fy) * r;
        }
}

static int jam(double mu, uint64_t seed, size_t n, double pressure, struct dem_system *s,
               struct dem_jam_result *r)
{
    struct dem_jam_params p;
    dem_jam_defaults(&p);
    p.mu = mu;
    p.seed = seed;
    p.n = n;
    p.pressure = pressure;
    int rc = dem_jam(&p, s, r);
    if (rc)
        printf("  jam mu %g seed %llu failed: %s\n", mu, (unsigned long long)seed, s->errmsg);
    return rc;
}

static void check_static(const struct dem_system *s, const struct dem_jam_result *r,
                         const char *what)
{
    struct sums c;
    contact_sums(s, &c);
    const double area = s->box.lx * s->box.ly;
    const double p = dem_observe_pressure(s);
    NOTE("%s: phi %.5f P %.4e Z %.4f rattlers %.3f; Love %.2e, asymmetry del %.2e P "
         "(sum delta t / A = %.2e P), branch %.2e P",
         what, r->phi, p, r->coord.z, r->coord.rattler_fraction,
         c.f_dot_del / (2.0 * p * area) - 1.0, c.cross_del / area / p, c.delta_t / area / p,
         c.cross_branch / area / p);
    CHECK_REL(c.f_dot_del, 2.0 * p * area, 1e-8);
    CHECK_NEAR(c.cross_branch / area, 0.0, 1e-6 * p);
    /* del form: sigma_yx - sigma_xy = -(1/A) sum delta t exactly up to the torque balance */
    CHECK_NEAR((c.cross_del + c.delta_t) / area, 0.0, 1e-6 * p);
    double sig[4];
    dem_observe_stress(s, sig);
    CHECK_NEAR(sig[2] - sig[1], c.cross_del / area, 1e-9 * p);
    CHECK_REL(r->pressure, 4e-3, 0.02);
}

static void test_j1_j3(void)
{
    struct dem_system s;
    struct dem_jam_result r;
    if (jam(0.3, 11, 160, 4e-3, &s, &r) != DEM_OK) {
        CHECK(0);
        return;
    }
    check_static(&s, &r, "J1/J3 mu 0.3 N 160");
    CHECK(r.coord.z >= 3.0);
    CHECK(r.coord.n_kept > s.n / 2);
    /* what the JSON and the file report is the state's own */
    struct dem_coordination c;
    CHECK_EQ_INT(dem_observe_coordination(&s, 2, &c), DEM_OK);
    CHECK(c.z == r.coord.z);
    CHECK_REL(r.phi, dem_observe_packing_fraction(&s), 1e-15);
    dem_system_release(&s);
}

static void test_j2(void)
{
    struct dem_system s;
    struct dem_jam_result r;
    if (jam(0.0, 5, 160, 1e-5, &s, &r) != DEM_OK) {
        CHECK(0);
        return;
    }
    NOTE("J2 mu 0, P %.3e: N' = %zu non-rattlers, N_c = %zu contacts among them (need >= %zu),"
         " Z %.4f, phi %.5f",
         r.pressure, r.coord.n_kept, r.coord.n_contacts_kept, 2 * r.coord.n_kept - 1, r.coord.z,
         r.phi);
    CHECK_REL(r.pressure, 1e-5, 0.02);
    CHECK(r.coord.n_contacts_kept >= 2 * r.coord.n_kept - 1);
    CHECK(r.coord.n_kept > s.n / 2);
    dem_system_release(&s);
}

/* Same seed, same bits; the file round trip keeps every array and spring. */
static void test_determinism_and_file(void)
{
    struct dem_system a, b, c;
    struct dem_jam_result ra, rb;
    if (jam(0.1, 3, 100, 4e-3, &a, &ra) || jam(0.1, 3, 100, 4e-3, &b, &rb)) {
        CHECK(0);
        return;
    }
    const size_t nd = a.n * sizeof(double);
    CHECK(memcmp(a.x, b.x, nd) == 0 && memcmp(a.y, b.y, nd) == 0);
    CHECK(a.nl.n_slots == b.nl.n_slots &&
          memcmp(a.nl.sx, b.nl.sx, a.nl.n_slots * sizeof(double)) == 0);
    CHECK(ra.n_dem_steps == rb.n_dem_steps && ra.phi == rb.phi);

    char dir[] = "/tmp/dq.XXXXXX", path[64];
    CHECK(mkdtemp(dir) != NULL);
    snprintf(path, sizeof path, "%s/p.h5", dir);
    struct dem_jam_params p;
    dem_jam_defaults(&p);
    struct dem_packing_info info = {.has_jam = 1, .jam = p, .result = ra, .law = a.law};
    CHECK_EQ_INT(dem_packing_write(&a, path, &info), DEM_OK);
    struct dem_history h;
    struct dem_packing_info got;
    CHECK_EQ_INT(dem_packing_read(&c, path, &h, &got), DEM_OK);
    CHECK(got.has_jam && got.result.phi == ra.phi && got.law.mu == a.law.mu);
    c.law = a.law;
    CHECK_EQ_INT(dem_system_setup_history(&c, 0.3, &h), DEM_OK);
    CHECK(memcmp(a.x, c.x, nd) == 0 && memcmp(a.r, c.r, nd) == 0);
    CHECK(memcmp(a.fx, c.fx, nd) == 0 && memcmp(a.tq, c.tq, nd) == 0);
    CHECK_EQ_INT(dem_observe_n_contacts(&c), dem_observe_n_contacts(&a));
    dem_history_release(&h);
    dem_system_release(&c);

    /* a truncated file is refused, not half read */
    FILE *fp = fopen(path, "r+b");
    CHECK(fp != NULL);
    if (fp) {
        CHECK(ftruncate(fileno(fp), 2000) == 0);
        fclose(fp);
    }
    CHECK(dem_packing_read(&c, path, &h, NULL) < 0);
    NOTE("truncated packing: %s", c.errmsg);
    unlink(path);
    rmdir(dir);
    dem_system_release(&a);
    dem_system_release(&b);
}

static void test_bad_parameters(void)
{
    struct dem_jam_params p;
    char msg[256];
    dem_jam_defaults(&p);
    CHECK_EQ_INT(dem_jam_check(&p, msg, sizeof msg), DEM_OK);
    p.mu = -0.1;
    CHECK_EQ_INT(dem_jam_check(&p, msg, sizeof msg), DEM_EINVAL);
    p.mu = NAN;
    CHECK_EQ_INT(dem_jam_check(&p, msg, sizeof msg), DEM_EINVAL);
    dem_jam_defaults(&p);
    p.n = 1;
    CHECK_EQ_INT(dem_jam_check(&p, msg, sizeof msg), DEM_EINVAL);
    dem_jam_defaults(&p);
    p.pressure = 0.0;
    CHECK_EQ_INT(dem_jam_check(&p, msg, sizeof msg), DEM_EINVAL);
    /* an unreachable target: the compression gives up at phi_max with a message */
    struct dem_system s;
    struct dem_jam_result r;
    dem_jam_defaults(&p);
    p.n = 64;
    p.pressure = 0.5;
    p.phi_max = 0.86;
    CHECK_EQ_INT(dem_jam(&p, &s, &r), DEM_EINVAL);
    NOTE("unreachable target: %s", s.errmsg);
    CHECK(strstr(s.errmsg, "unreachable") != NULL);
}

int main(void)
{
    test_bad_parameters();
    test_determinism_and_file();
    test_j1_j3();
    test_j2();
    return CHECK_SUMMARY();
}
