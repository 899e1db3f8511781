/* test_kernel.c - the contact kernels (contact.c: portable scalar; contact_avx2.c: four rows
 * per AVX2 vector; contact_avx512.c: eight rows per AVX-512 vector) give the same bits:
 * forces, torques, virials, springs and touch flags after every step of a dense, sheared,
 * partly driven periodic system whose contacts slide, stick, open and close; and the whole
 * trajectory is the same. Every vector kernel this CPU runs is compared with the scalar one
 * (the test says which it cannot run); skipped (exit 77) only if it runs none. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"
#include "same_system.h"

/* Contacts whose tangential force is at the Coulomb cap (from the per-entry pair forces). */
static size_t n_sliding(const struct dem_system *s)
{
    size_t c = 0;
    for (size_t i = 0; i < s->n; i++)
        DEM_NL_ROW(&s->nl, i, k)
        {
            if (!s->nl.is_touching[k])
                continue;
            uint32_t j = s->nl.j[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
            dem_box_min_image(&s->box, &dx, &dy);
            double d2 = dx * dx + dy * dy, f1 = s->nl.pf1[k], f2 = s->nl.pf2[k];
            double fn = (f1 * dx + f2 * dy) / sqrt(d2);
            double t1 = f1 - fn * dx / sqrt(d2), t2 = f2 - fn * dy / sqrt(d2);
            c += sqrt(t1 * t1 + t2 * t2) > 0.999 * s->law.mu * fabs(fn);
        }
    return c;
}

/* 603 disks: the last slice of eight rows is partly empty */
static void make(struct dem_system *a)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    struct dem_system p;
    CHECK_EQ_INT(dem_pack_dense(&p, 603, 0.86, 11, &law, 0.3), DEM_OK);
    CHECK_EQ_INT(dem_system_init(a, p.n), DEM_OK);
    memcpy(a->x, p.x, p.n * sizeof *p.x);
    memcpy(a->y, p.y, p.n * sizeof *p.y);
    memcpy(a->r, p.r, p.n * sizeof *p.r);
    a->box = p.box;
    a->law = p.law;
    /* a shear flow with noise, so that contacts slide; every 15th disk driven */
    struct dem_rng g;
    dem_rng_seed(&g, 5);
    for (size_t i = 0; i < a->n; i++) {
        double u = (a->y[i] - a->box.ylo) / a->box.ly - 0.5;
        a->vx[i] = 2e-2 * u + 2e-3 * (dem_rng_uniform(&g) - 0.5);
        a->vy[i] = 2e-3 * (dem_rng_uniform(&g) - 0.5);
        a->w[i] = 2e-2 * (dem_rng_uniform(&g) - 0.5);
        a->is_driven[i] = i % 15 == 4;
    }
    dem_system_release(&p);
}

/* The scalar kernel on one copy, kernel k on another: the same bits after every step. */
static void compare(enum dem_kernel k, const char *name)
{
    struct dem_system a, b;
    make(&a);
    /* setup (no spring update; new contacts have zero springs) with each kernel */
    CHECK_EQ_INT(dem_system_clone(&b, &a), DEM_OK);
    dem_contact_kernel_select(DEM_KERNEL_SCALAR);
    CHECK_EQ_INT(dem_system_setup(&a, 0.3), DEM_OK);
    CHECK_EQ_INT(dem_contact_kernel_select(k), k);
    CHECK_EQ_INT(dem_system_setup(&b, 0.3), DEM_OK);
    CHECK(same_system(&a, &b));

    size_t slid = 0, steps_same = 0, driven_pairs = 0;
    const int steps = 3000;
    for (int t = 0; t < steps; t++) {
        dem_contact_kernel_select(DEM_KERNEL_SCALAR);
        CHECK_EQ_INT(dem_system_step(&a), DEM_OK);
        dem_contact_kernel_select(k);
        CHECK_EQ_INT(dem_system_step(&b), DEM_OK);
        steps_same += same_system(&a, &b);
        if (t % 100 == 0) {
            slid += n_sliding(&a);
            driven_pairs += a.virial_driven[0] != 0.0;
        }
    }
    NOTE("%s against scalar, %d steps: %zu identical; %zu sliding contacts seen in 30 samples, "
         "%zu samples with driven pairs, %llu list builds, %zu contacts at the end",
         name, steps, steps_same, slid, driven_pairs, (unsigned long long)a.nl.n_builds,
         dem_observe_n_contacts(&a));
    CHECK_EQ_INT(steps_same, (size_t)steps);
    CHECK(slid > 0);
    CHECK(driven_pairs > 0);
    CHECK(a.nl.n_builds > 2);
    dem_system_release(&a);
    dem_system_release(&b);
}

int main(void)
{
    static const struct {
        enum dem_kernel k;
        const char *name;
    } vec[] = {{DEM_KERNEL_AVX2, "AVX2"}, {DEM_KERNEL_AVX512, "AVX-512"}};
    int ran = 0;
    for (size_t v = 0; v < sizeof vec / sizeof vec[0]; v++) {
        if (!dem_contact_kernel_available(vec[v].k)) {
            printf("NOTE: this CPU (or build) has no %s: its kernel is not tested here\n",
                   vec[v].name);
            continue;
        }
        compare(vec[v].k, vec[v].name);
        ran++;
    }
    if (!ran) {
        printf("SKIPPED: this CPU (or build) runs no vector kernel; only the scalar one runs\n");
        return 77;
    }
    return CHECK_SUMMARY();
}
