/* contact_kernel.h - internal: the vector passes over the rows (contact_avx512.c compiled for
 * AVX-512, contact_avx2.c for AVX2), called by contact.c. Not part of the public API (dem.h). */
#ifndef DEMQ_CONTACT_KERNEL_H
#define DEMQ_CONTACT_KERNEL_H

#include "core_internal.h"

/* Slices per block of the virial's partial sums: the sums are made block by block, then added
 * in block order, so that threads working whole blocks give the bits of one thread. */
#define DEM_VIRIAL_BLOCK (DEM_NL_VBLOCK_DISKS / DEM_NL_W)

/* 1 if this CPU runs the AVX-512 kernel (x86-64-v4) and it was built in. */
int dem_contact_avx512_available(void);
/* The partner records (nl->rec) of particles lo..hi-1, lo a multiple of 8: before the rows. */
void dem_contact_avx512_pack(const struct dem_system *s, size_t lo, size_t hi);
/* Pass 1 of dem_contact_forces (contact.c) over slices b0..b1-1 (b0 a multiple of
 * DEM_VIRIAL_BLOCK): row sums into fx, fy, tq, per-entry results into nl->pf1, pf2, ptj,
 * springs and touch flags, and for each block k of DEM_VIRIAL_BLOCK slices its virial partial
 * sums, blk[k][c][i mod 8] (c: xx, xy, yx, yy, then the same for pairs with a driven
 * partner), each summed from +0 in slot order. */
void dem_contact_avx512_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                             double (*blk)[8][DEM_NL_W]);

/* The same for AVX2 (contact_avx2.c): the same records, the same results, bit for bit. */
int dem_contact_avx2_available(void);
void dem_contact_avx2_pack(const struct dem_system *s, size_t lo, size_t hi);
void dem_contact_avx2_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                           double (*blk)[8][DEM_NL_W]);

#endif
