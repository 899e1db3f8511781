/* test_neigh.c - VERIFICATION C15: the forces of a dense random configuration, and a whole
 * run, do not depend on the neighbour-list skin or on when the list was rebuilt, to the bit.
 * Also: the list finds exactly the pairs a brute-force search finds, and keeps each contact's
 * tangential history across rebuilds; dem_system_reorder() (jamming puts the disks back in the
 * engine's order as they move) keeps every disk, spring and force, and the motion. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core_internal.h" /* the list layout: white-box */
#include "dem.h"

static int same_bits(const double *a, const double *b, size_t n)
{
    return memcmp(a, b, n * sizeof *a) == 0;
}

static int same_state(const struct dem_system *a, const struct dem_system *b)
{
    size_t n = a->n;
    return a->n == b->n && same_bits(a->x, b->x, n) && same_bits(a->y, b->y, n) &&
           same_bits(a->vx, b->vx, n) && same_bits(a->vy, b->vy, n) && same_bits(a->w, b->w, n) &&
           same_bits(a->fx, b->fx, n) && same_bits(a->fy, b->fy, n) && same_bits(a->tq, b->tq, n);
}

/* A dense packing, then random velocities and spins so that every contact slides or sticks
 * and carries a non-trivial history. */
static void make(struct dem_system *s, double skin)
{
    struct dem_law law;
    dem_law_paper(&law, 0.3);
    int rc = dem_pack_dense(s, 600, 0.86, 7, &law, skin);
    CHECK_EQ_INT(rc, DEM_OK);
    struct dem_rng g;
    dem_rng_seed(&g, 99);
    for (size_t i = 0; i < s->n; i++) {
        s->vx[i] = 1e-3 * (dem_rng_uniform(&g) - 0.5);
        s->vy[i] = 1e-3 * (dem_rng_uniform(&g) - 0.5);
        s->w[i] = 1e-3 * (dem_rng_uniform(&g) - 0.5);
    }
}

/* Right after a build: the list holds exactly the pairs closer than r_i + r_j + skin (with
 * skin = 0: the pairs in contact, which must be listed at any time between builds). */
static void check_complete(const struct dem_system *s, double skin)
{
    size_t missing = 0, want = 0;
    for (uint32_t i = 0; i < s->n; i++)
        for (uint32_t j = i + 1; j < s->n; j++) {
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
            dem_box_min_image(&s->box, &dx, &dy);
            double cut = s->r[i] + s->r[j] + skin;
            if (dx * dx + dy * dy >= cut * cut)
                continue;
            want++;
            int found = 0;
            DEM_NL_ROW(&s->nl, i, k)
            found |= s->nl.j[k] == j;
            missing += !found;
        }
    CHECK_EQ_INT(missing, 0);
    if (skin > 0.0)
        CHECK_EQ_INT(s->nl.n_pairs, want);
    for (uint32_t i = 0; i < s->n; i++)
        for (size_t k = s->nl.first[i] + DEM_NL_W; k < s->nl.last[i]; k += DEM_NL_W)
            CHECK(s->nl.j[k - DEM_NL_W] < s->nl.j[k]);
}

/* the spring of pair (id_a, id_b) in s, seen from id_a; 0 if they do not touch */
static int spring_of(const struct dem_system *s, const uint32_t *index_of, int64_t id_a,
                     int64_t id_b, double out[2])
{
    uint32_t i = index_of[id_a], j = index_of[id_b], lo = i < j ? i : j, hi = i < j ? j : i;
    DEM_NL_ROW(&s->nl, lo, k)
    if (s->nl.j[k] == hi && s->nl.is_touching[k]) {
        const double sign = lo == i ? 1.0 : -1.0;
        out[0] = sign * s->nl.sx[k];
        out[1] = sign * s->nl.sy[k];
        return 1;
    }
    return 0;
}

static void test_reorder(void)
{
    struct dem_system a, b;
    make(&a, 0.3);
    CHECK_EQ_INT(dem_system_run(&a, 1000), DEM_OK); /* springs of every kind */
    CHECK_EQ_INT(dem_system_clone(&b, &a), DEM_OK);
    CHECK_EQ_INT(dem_system_reorder(&b), DEM_OK);
    CHECK(b.is_setup && b.n == a.n);
    const size_t n = a.n;
    /* index of each id, in a and in b (ids are 1..n) */
    uint32_t *ia = calloc(n + 1, sizeof *ia), *ib = calloc(n + 1, sizeof *ib);
    for (uint32_t i = 0; i < n; i++) {
        ia[a.id[i]] = i;
        ib[b.id[i]] = i;
    }
    size_t moved = 0, same = 0, n_touch_a = 0, n_touch_b = 0, springs_ok = 0;
    double f_max = 0.0, fdiff = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        const uint32_t k = ib[a.id[i]];
        moved += k != i;
        same += a.x[i] == b.x[k] && a.y[i] == b.y[k] && a.vx[i] == b.vx[k] && a.vy[i] == b.vy[k] &&
                a.w[i] == b.w[k] && a.r[i] == b.r[k];
        const double d[3] = {a.fx[i] - b.fx[k], a.fy[i] - b.fy[k], a.tq[i] - b.tq[k]};
        for (int c = 0; c < 3; c++)
            fdiff = fabs(d[c]) > fdiff ? fabs(d[c]) : fdiff;
        f_max = fabs(a.fx[i]) > f_max ? fabs(a.fx[i]) : f_max;
        DEM_NL_ROW(&a.nl, i, q)
        if (a.nl.is_touching[q]) {
            n_touch_a++;
            double sa[2], sb[2];
            spring_of(&a, ia, a.id[i], a.id[a.nl.j[q]], sa);
            springs_ok +=
                spring_of(&b, ib, a.id[i], a.id[a.nl.j[q]], sb) && sa[0] == sb[0] && sa[1] == sb[1];
        }
        DEM_NL_ROW(&b.nl, i, q)
        n_touch_b += b.nl.is_touching[q];
    }
    NOTE("reorder: %zu of %zu disks moved in the order; %zu contacts; largest force difference "
         "%.2g (largest force %.3g)",
         moved, n, n_touch_a, fdiff, f_max);
    CHECK(moved > n / 10);
    CHECK_EQ_INT(same, n);
    CHECK(n_touch_a > n);
    CHECK_EQ_INT(n_touch_b, n_touch_a);
    CHECK_EQ_INT(springs_ok, n_touch_a);
    CHECK(fdiff == 0.0); /* carried with their disks, not recomputed */
    /* and the motion goes on: 500 steps later the disks are where they would have been */
    CHECK_EQ_INT(dem_system_run(&a, 500), DEM_OK);
    CHECK_EQ_INT(dem_system_run(&b, 500), DEM_OK);
    double dmax = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        const uint32_t k = ib[a.id[i]];
        double dx = a.x[i] - b.x[k], dy = a.y[i] - b.y[k];
        dem_box_min_image(&a.box, &dx, &dy);
        dmax = fmax(dmax, fmax(fabs(dx), fabs(dy)));
    }
    NOTE("reorder: largest position difference after 500 steps %.2g", dmax);
    CHECK(dmax < 1e-12);
    free(ia);
    free(ib);
    dem_system_release(&a);
    dem_system_release(&b);
}

int main(void)
{
    test_reorder();
    /* the packing itself is made by DEM steps: it must come out the same for any skin */
    struct dem_system a, b, c;
    make(&a, 0.05);
    make(&b, 0.3);
    make(&c, 1.5);
    CHECK(same_bits(a.x, b.x, a.n) && same_bits(a.x, c.x, a.n));
    CHECK(same_bits(a.y, b.y, a.n) && same_bits(a.y, c.y, a.n));
    check_complete(&a, 0.0);
    CHECK_EQ_INT(dem_neigh_build(&a), DEM_OK);
    check_complete(&a, a.nl.skin);
    CHECK_EQ_INT(dem_neigh_build(&c), DEM_OK);
    check_complete(&c, c.nl.skin);
    NOTE("n = %zu, pairs in list: %zu (skin 0.05), %zu (skin 1.5); contacts %zu", a.n, a.nl.n_pairs,
         c.nl.n_pairs, dem_observe_n_contacts(&a));

    /* forces of the same configuration with three skins */
    dem_contact_forces(&a, 0);
    dem_contact_forces(&b, 0);
    dem_contact_forces(&c, 0);
    CHECK(same_state(&a, &b));
    CHECK(same_state(&a, &c));

    /* a run: small skin (many rebuilds), large skin (few), and a rebuild before every step */
    const int steps = 3000;
    for (int k = 0; k < steps; k++) {
        dem_system_step(&a);
        dem_system_step(&b);
        dem_neigh_build(&c);
        dem_system_step(&c);
    }
    NOTE("builds over %d steps: %llu (skin 0.05), %llu (skin 0.3), %llu (every step)", steps,
         (unsigned long long)a.nl.n_builds, (unsigned long long)b.nl.n_builds,
         (unsigned long long)c.nl.n_builds);
    CHECK(a.nl.n_builds > b.nl.n_builds);
    CHECK(same_state(&a, &b));
    CHECK(same_state(&a, &c));
    check_complete(&a, 0.0);
    check_complete(&b, 0.0);

    /* history survives a rebuild: every touching pair keeps its spring, bit for bit */
    size_t n_touch = 0, n_kept = 0;
    size_t n_slots = b.nl.n_slots;
    uint32_t *pj = malloc(n_slots * sizeof *pj);
    double *psx = malloc(n_slots * sizeof *psx);
    size_t *pfirst = malloc((b.n + 1) * sizeof *pfirst);
    size_t *plast = malloc((b.n + 1) * sizeof *plast);
    uint8_t *pt = malloc(n_slots);
    memcpy(pj, b.nl.j, n_slots * sizeof *pj);
    memcpy(psx, b.nl.sx, n_slots * sizeof *psx);
    memcpy(pfirst, b.nl.first, b.n * sizeof *pfirst);
    memcpy(plast, b.nl.last, b.n * sizeof *plast);
    memcpy(pt, b.nl.is_touching, n_slots);
    b.nl.skin = 0.8; /* a different list */
    CHECK_EQ_INT(dem_neigh_build(&b), DEM_OK);
    for (uint32_t i = 0; i < b.n; i++)
        for (size_t k = pfirst[i]; k < plast[i]; k += DEM_NL_W) {
            if (!pt[k])
                continue;
            n_touch++;
            DEM_NL_ROW(&b.nl, i, q)
            if (b.nl.j[q] == pj[k] && b.nl.is_touching[q] && b.nl.sx[q] == psx[k])
                n_kept++;
        }
    CHECK(n_touch > 0);
    CHECK_EQ_INT(n_kept, n_touch);
    free(pj);
    free(psx);
    free(pfirst);
    free(plast);
    free(pt);
    dem_system_release(&a);
    dem_system_release(&b);
    dem_system_release(&c);
    return CHECK_SUMMARY();
}
