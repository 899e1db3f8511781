/* contact_kernel.h - internal: the AVX-512 pass over the rows (contact_avx512.c, compiled for
 * AVX-512), called by contact.c. Not part of the public API (dem.h). */
#ifndef DEMQ_CONTACT_KERNEL_H
#define DEMQ_CONTACT_KERNEL_H

#include "dem.h"

/* 1 if this CPU runs the AVX-512 kernel (F, DQ, BW, VL) and it was built in. */
int dem_contact_avx512_available(void);
/* Pass 1 of dem_contact_forces (contact.c): row sums into fx, fy, tq, per-entry results into
 * nl->pf1, pf2, ptj, springs and touch flags, virial partial sums added to acc[c][i mod 8]
 * (c: xx, xy, yx, yy, then the same for pairs with a driven partner). */
void dem_contact_rows_avx512(struct dem_system *s, int update_history, double acc[8][DEM_NL_W]);

#endif
