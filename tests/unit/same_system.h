/* same_system.h - two systems hold the same bits: positions, velocities, spins, forces,
 * torques, image counters, virials, and the list with its springs and touch flags (test_kernel,
 * test_threads). */
#ifndef DEMQ_TEST_SAME_SYSTEM_H
#define DEMQ_TEST_SAME_SYSTEM_H

#include <string.h>

#include "dem.h"

static int same_bytes(const void *a, const void *b, size_t bytes)
{
    return memcmp(a, b, bytes) == 0;
}

static int same_system(const struct dem_system *a, const struct dem_system *b)
{
    const size_t nd = a->n * sizeof(double);
    const struct dem_neigh *p = &a->nl, *q = &b->nl;
    return a->n == b->n && same_bytes(a->x, b->x, nd) && same_bytes(a->y, b->y, nd) &&
           same_bytes(a->vx, b->vx, nd) && same_bytes(a->vy, b->vy, nd) &&
           same_bytes(a->w, b->w, nd) && same_bytes(a->fx, b->fx, nd) &&
           same_bytes(a->fy, b->fy, nd) && same_bytes(a->tq, b->tq, nd) &&
           same_bytes(a->ix, b->ix, a->n * sizeof *a->ix) &&
           same_bytes(a->iy, b->iy, a->n * sizeof *a->iy) &&
           same_bytes(a->virial, b->virial, sizeof a->virial) &&
           same_bytes(a->virial_driven, b->virial_driven, sizeof a->virial_driven) &&
           p->n_slots == q->n_slots && p->n_builds == q->n_builds &&
           same_bytes(p->j, q->j, p->n_slots * sizeof *p->j) &&
           same_bytes(p->is_touching, q->is_touching, p->n_slots) &&
           same_bytes(p->sx, q->sx, p->n_slots * sizeof *p->sx) &&
           same_bytes(p->sy, q->sy, p->n_slots * sizeof *p->sy);
}

#endif
