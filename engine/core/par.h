/* par.h - internal: the engine's threads (OpenMP). A parallel loop gives each thread one
 * contiguous range of the work, cut at multiples of a grain, and every result is either per
 * element or summed in an order fixed by the data alone (never by the thread count), so a run
 * gives the same bits with any number of threads (dem_system.n_threads). */
#ifndef DEMQ_PAR_H
#define DEMQ_PAR_H

#include <stddef.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "core_internal.h"

/* The threads a system's loops use: n_threads, but at most one per DEM_DISKS_PER_THREAD disks
 * (below that a thread's share costs more in synchronisation, about ten fork, join and barrier
 * points a step, than it saves: 1000 disks ran 2.7 times slower on two threads). */
#define DEM_DISKS_PER_THREAD 2500
static inline int dem_threads(const struct dem_system *s)
{
    const size_t cap = s->n / DEM_DISKS_PER_THREAD;
    const int t = s->n_threads > 1 ? s->n_threads : 1;
    return (size_t)t <= cap ? t : (cap > 1 ? (int)cap : 1);
}
/* Runs CALL (a function that takes its share with dem_par_range) on s's threads; with one
 * thread it is a plain call: an OpenMP region, even of one thread, costs microseconds. */
#define DEM_RUN(s, CALL)                                                                           \
    do {                                                                                           \
        const int nt_ = dem_threads(s);                                                            \
        if (nt_ > 1) {                                                                             \
            _Pragma("omp parallel num_threads(nt_)") CALL;                                         \
        } else {                                                                                   \
            CALL;                                                                                  \
        }                                                                                          \
    } while (0)
/* inside such a function: every thread waits here (a no-op on one thread) */
#define DEM_BARRIER _Pragma("omp barrier")

/* This thread's range [lo, hi) of [0, n), in units of grain. */
static inline void dem_par_range(size_t n, size_t grain, size_t *lo, size_t *hi)
{
#ifdef _OPENMP
    const size_t t = (size_t)omp_get_thread_num(), nt = (size_t)omp_get_num_threads();
#else
    const size_t t = 0, nt = 1;
#endif
    const size_t units = (n + grain - 1) / grain, per = (units + nt - 1) / nt;
    *lo = t * per * grain < n ? t * per * grain : n;
    *hi = *lo + per * grain < n ? *lo + per * grain : n;
}

#endif
