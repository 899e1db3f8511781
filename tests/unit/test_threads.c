/* test_threads.c - the engine's threads (dem_system.n_threads, engine/par.h) change no bit:
 * a dense, sheared, partly driven periodic system whose contacts slide, stick, open and close
 * (the system of test_kernel) is run 1000 steps with 1, 2 and 3 threads, with each contact
 * kernel this CPU runs, and positions, velocities, forces, torques, virials, springs and touch
 * flags are compared after every step. 7601 disks (a thread needs 2500: three can run): the last
 * block of the virial's partial sums and the last slice are partly empty, and the 3 threads get
 * ranges of unequal length. The same steps made by one dem_system_run on 2 threads (the second
 * half kick, the next first half and the neighbour check in one pass) give the same bits. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"
#include "same_system.h"

static void make(struct dem_system *a)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    struct dem_system p;
    CHECK_EQ_INT(dem_pack_dense(&p, 7601, 0.86, 11, &law, 0.3), DEM_OK);
    CHECK_EQ_INT(dem_system_init(a, p.n), DEM_OK);
    memcpy(a->x, p.x, p.n * sizeof *p.x);
    memcpy(a->y, p.y, p.n * sizeof *p.y);
    memcpy(a->r, p.r, p.n * sizeof *p.r);
    a->box = p.box;
    a->law = p.law;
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

static void run(enum dem_kernel k, const char *name)
{
    if (dem_contact_kernel_select(k) != k) {
        NOTE("%s kernel: not on this CPU, skipped", name);
        return;
    }
    /* s[3]: the same steps in one dem_system_run on 2 threads (its fused passes between steps) */
    struct dem_system s[4];
    make(&s[0]);
    for (int t = 1; t < 4; t++)
        CHECK_EQ_INT(dem_system_clone(&s[t], &s[0]), DEM_OK);
    for (int t = 0; t < 4; t++) {
        s[t].n_threads = t < 3 ? t + 1 : 2;
        CHECK_EQ_INT(dem_system_threads(&s[t]), t < 3 ? t + 1 : 2);
        CHECK_EQ_INT(dem_system_setup(&s[t], 0.3), DEM_OK);
    }
    CHECK(same_system(&s[0], &s[1]) && same_system(&s[0], &s[2]));
    size_t same2 = 0, same3 = 0, driven_pairs = 0;
    const int steps = 1000;
    for (int k2 = 0; k2 < steps; k2++) {
        for (int t = 0; t < 3; t++)
            CHECK_EQ_INT(dem_system_step(&s[t]), DEM_OK);
        same2 += same_system(&s[0], &s[1]);
        same3 += same_system(&s[0], &s[2]);
        driven_pairs += s[0].virial_driven[0] != 0.0;
    }
    CHECK_EQ_INT(dem_system_run(&s[3], steps), DEM_OK);
    const int run_same = same_system(&s[0], &s[3]) && s[3].step == s[0].step;
    NOTE("%s kernel, %d steps: identical with 2 threads %zu, with 3 threads %zu; %llu list "
         "builds, %zu contacts, %zu steps with driven pairs; dem_system_run on 2 threads %s",
         name, steps, same2, same3, (unsigned long long)s[0].nl.n_builds,
         dem_observe_n_contacts(&s[0]), driven_pairs, run_same ? "identical" : "DIFFERENT");
    CHECK(run_same);
    CHECK_EQ_INT(same2, (size_t)steps);
    CHECK_EQ_INT(same3, (size_t)steps);
    CHECK(s[0].nl.n_builds > 2);
    CHECK(driven_pairs > 0);
    for (int t = 0; t < 4; t++)
        dem_system_release(&s[t]);
}

int main(void)
{
    /* the cap: one thread per 2500 disks */
    struct dem_system c;
    CHECK_EQ_INT(dem_system_init(&c, 6000), DEM_OK);
    c.n_threads = 8;
    CHECK_EQ_INT(dem_system_threads(&c), 2);
    c.n_threads = 0;
    CHECK_EQ_INT(dem_system_threads(&c), 1);
    dem_system_release(&c);
    CHECK_EQ_INT(dem_system_init(&c, 1000), DEM_OK);
    c.n_threads = 2;
    CHECK_EQ_INT(dem_system_threads(&c), 1);
    dem_system_release(&c);

    run(DEM_KERNEL_SCALAR, "scalar");
    run(DEM_KERNEL_AVX2, "AVX2");
    run(DEM_KERNEL_AVX512, "AVX-512");
    return CHECK_SUMMARY();
}
