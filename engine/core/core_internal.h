/* core_internal.h - internal to the engine's layers (and white-box tests), not part of the
 * public surface (dem.h): the neighbour list's SELL layout, 64-byte aligned allocation, the
 * particle order keys, and the attributes of hot loops. */
#ifndef DEM_CORE_INTERNAL_H
#define DEM_CORE_INTERNAL_H

#include "dem_core.h"

/* Hot per-particle loops are compiled three times, for x86-64 baseline, AVX2 (x86-64-v3) and
 * AVX-512 (x86-64-v4), and the loader picks the version this CPU runs. All do the same IEEE
 * operations (the engine is built without FMA contraction), so the results are the same bits. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__AVX512F__)
#define DEM_HOT_LOOP __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DEM_HOT_LOOP
#endif
/* The arrays of a loop do not overlap (GCC 12 does not vectorise some loops over several
 * restrict pointers without being told). */
/* the engine is built with GCC; clang reads it for the fuzzers and clang-tidy */
#ifdef __clang__
#define DEM_IVDEP
#else
#define DEM_IVDEP _Pragma("GCC ivdep")
#endif

/* The list's slices (dem_core.h, struct dem_neigh): slot s of row i is entry
 * k = DEM_NL_W (slice_first[i / DEM_NL_W] + s) + (i mod DEM_NL_W); DEM_NL_ROW(nl, i, k) runs k
 * over row i. */
#define DEM_NL_W 8
#define DEM_NL_VBLOCK_DISKS 64 /* disks per block of the virial's partial sums (contact.c) */
#define DEM_NL_ROW(nl, i, k) for (size_t k = (nl)->first[i]; k < (nl)->last[i]; k += DEM_NL_W)

/* 64-byte aligned memory (free() releases it), rounded up to whole 64-byte lines: the arrays
 * the AVX-512 kernel loads whole vectors from. */
void *dem_neigh_alloc64(size_t bytes);

/* Morton (Z-order) key of cell (a, b): interleaved bits, 16 per coordinate (the order in which
 * jamming places its disks). */
uint32_t dem_system_morton(uint32_t a, uint32_t b);
/* The key of the engine's particle order: bands of height `band` in y, bottom to top, and
 * within a band cells of width `band` in x, left to right (16 bits each, clamped). With bands
 * of a quarter of a large diameter the half-list rows come out even: 3.2 list slots per disk
 * on jammed packings, against 3.75 along a Z-order curve (docs/performance.md). */
uint32_t dem_system_order_key(double x, double y, double xlo, double ylo, double band);
#define DEM_ORDER_BAND (0.5 * DEM_R_LARGE) /* a quarter of a large diameter */

#endif
