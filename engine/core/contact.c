/* contact.c - the contact law of MODEL.md section 2: linear spring-dashpot normal force and a
 * Cundall-Strack tangential spring capped by Coulomb friction, computed operation for
 * operation as LAMMPS pair gran/hooke/history does with its z components zero, so that each
 * pair's force rounds alike. It does not find pairs (neigh.c) or move particles (integrate.c).
 *
 * The evaluation has two passes over the half list (dem.h, struct dem_neigh):
 * 1. rows: each pair's force, torque and new spring; the force on row particle i is summed
 *    over its row in ascending j, starting from +0; the pair's force and the torque on j are
 *    kept per entry (pf1, pf2, ptj);
 * 2. columns: the force on p from each partner i < p is subtracted, in ascending i.
 * So the sum on every disk runs in an order fixed by which pairs touch, never by the skin or
 * by when the list was built (VERIFICATION C15), and a restart that rebuilds the list gets the
 * same bits. The virial is summed in eight interleaved partial sums (row particle i mod 8, each
 * in list order) per block of 64 rows, the blocks added in order, then the lanes in order.
 *
 * Threads (dem_system.n_threads, par.h) each take whole blocks of rows, then a range of
 * columns; one thread alone works them in turn, stretch by stretch: every sum keeps its
 * order, so any thread count gives the same bits.
 *
 * Pass 1 has three implementations with identical IEEE operations per pair and identical order
 * of every sum: rows_scalar() below, the AVX-512 one in contact_avx512.c, which works a slice
 * of eight rows at a time, one row per lane, and the AVX2 one in contact_avx2.c (half a slice
 * per vector). Non-touching lanes are masked out of every sum, so all give the same bits;
 * tests/unit/test_kernel.c checks it.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "contact_kernel.h"
#include "dem_core.h"
#include "par.h"

/* One pair, exactly the scalar form of the vector kernels. Returns 0 if the pair does not touch
 * (history cleared). Otherwise sets the pair force (f1, f2) on i, tor3, and the spring.
 *
 * The operations are LAMMPS's (pair_gran_hooke_history.cpp) with its z components zero, in an
 * order of demq's own that shortens each pair's dependency chain and takes fewer divisions
 * (DEM_VERSION 0.2.0; docs/engine.md): 1/r is r * (1/r^2) instead of a second division after
 * the square root; (v_r . del) / r^2 is formed once for the normal velocity and the damping;
 * the Coulomb test compares |F_t|^2 with (mu |F_n|)^2, so the root of |F_t|^2 is taken only
 * where a contact slides; the spring's rescaling uses m_eff gamma_t v_t * (1/k_t). Each of
 * these rounds at most an ulp or two differently from LAMMPS's form; the LAMMPS cross-check
 * (tests/integration/lammps_crosscheck.sh) holds them to its tolerances. */
static inline int pair(const struct dem_law *law, const struct dem_box *box, int update_history,
                       double xi, double yi, double vxi, double vyi, double wi, double ri,
                       double mi, int drv_i, double xj, double yj, double vxj, double vyj,
                       double wj, double rj, double mj, int drv_j, double *shx, double *shy,
                       double *delx_out, double *dely_out, double *f1_out, double *f2_out,
                       double *tor3_out)
{
    const double kn = law->kn, kt = law->kt, gamman = law->gamma_n, gammat = law->gamma_t;
    const double xmu = law->mu, dt = law->dt;
    double delx = xi - xj, dely = yi - yj;
    dem_box_min_image(box, &delx, &dely);
    const double rsq = delx * delx + dely * dely;
    const double radsum = ri + rj;
    if (rsq >= radsum * radsum) {
        *shx = 0.0;
        *shy = 0.0;
        return 0;
    }
    const double r = sqrt(rsq);
    const double rsqinv = 1.0 / rsq;
    const double rinv = r * rsqinv;

    /* relative translational velocity, its normal and tangential parts */
    const double vr1 = vxi - vxj, vr2 = vyi - vyj;
    const double vnr = (vr1 * delx + vr2 * dely) * rsqinv;
    const double vn1 = delx * vnr, vn2 = dely * vnr;
    const double vt1 = vr1 - vn1, vt2 = vr2 - vn2;

    /* relative rotational velocity (z) */
    const double wr3 = (ri * wi + rj * wj) * rinv;

    /* effective mass; a driven partner counts as infinitely heavy */
    double meff = mi * mj / (mi + mj);
    if (drv_i)
        meff = mj;
    if (drv_j)
        meff = mi;

    /* normal force: Hookean spring + velocity damping, not clamped */
    const double damp = meff * gamman * vnr;
    const double ccel = kn * (radsum - r) * rinv - damp;

    /* tangential slip velocity at the contact */
    const double vtr1 = vt1 + dely * wr3;
    const double vtr2 = vt2 - delx * wr3;

    /* Cundall-Strack spring: advance, then project onto the tangent line */
    double s1 = *shx, s2 = *shy;
    if (update_history) {
        s1 += vtr1 * dt;
        s2 += vtr2 * dt;
    }
    const double s1_adv = s1, s2_adv = s2; /* LAMMPS's shrmag is |s| before the projection */
    const double rsht = (s1 * delx + s2 * dely) * rsqinv;
    if (update_history) {
        s1 -= rsht * delx;
        s2 -= rsht * dely;
    }

    /* tangential force = spring + damping, capped at mu |F_n| */
    const double mgv1 = meff * gammat * vtr1, mgv2 = meff * gammat * vtr2;
    double fs1 = -(kt * s1 + mgv1);
    double fs2 = -(kt * s2 + mgv2);
    const double fs2sq = fs1 * fs1 + fs2 * fs2;
    const double fn = xmu * fabs(ccel * r);
    if (fs2sq > fn * fn) {
        /* LAMMPS tests shrmag = |s| != 0; |s|^2 != 0 is the same test without the root */
        if (s1_adv * s1_adv + s2_adv * s2_adv != 0.0) {
            const double ratio = fn / sqrt(fs2sq), ktinv = 1.0 / kt;
            const double t1 = mgv1 * ktinv, t2 = mgv2 * ktinv;
            s1 = ratio * (s1 + t1) - t1;
            s2 = ratio * (s2 + t2) - t2;
            fs1 *= ratio;
            fs2 *= ratio;
        } else {
            fs1 = 0.0;
            fs2 = 0.0;
        }
    }
    *shx = s1;
    *shy = s2;
    *delx_out = delx;
    *dely_out = dely;
    *f1_out = delx * ccel + fs1;
    *f2_out = dely * ccel + fs2;
    *tor3_out = rinv * (delx * fs2 - dely * fs1);
    return 1;
}

/* Row by row, each row's entries in slot order: for every row the order of the vector kernels,
 * and for each lane's (row mod 8) virial partial sums too, since a lane holds the rows of
 * consecutive slices one after another. Slices b0..b1-1, the virial per block. */
static void rows_scalar(struct dem_system *s, int update_history, size_t b0, size_t b1,
                        double (*blk)[8][DEM_NL_W])
{
    struct dem_neigh *nl = &s->nl;
    const size_t n = s->n;
    const double *x = s->x, *y = s->y, *vx = s->vx, *vy = s->vy, *w = s->w, *rad = s->r,
                 *mass = s->m;
    const uint8_t *driven = s->is_driven;
    for (size_t b = b0; b < b1; b++) {
        double(*acc)[DEM_NL_W] = blk[b / DEM_VIRIAL_BLOCK];
        if (b % DEM_VIRIAL_BLOCK == 0)
            memset(acc, 0, sizeof blk[0]);
        const size_t i0 = b * DEM_NL_W, lanes = n - i0 < DEM_NL_W ? n - i0 : DEM_NL_W;
        for (size_t lane = 0; lane < lanes; lane++) {
            const size_t i = i0 + lane;
            double fxi = 0.0, fyi = 0.0, tqi = 0.0, a[8];
            for (int c = 0; c < 8; c++)
                a[c] = acc[c][lane];
            const size_t k_end = (nl->slice_first[b] + nl->len[i]) * DEM_NL_W + lane;
            for (size_t k = nl->slice_first[b] * DEM_NL_W + lane; k < k_end; k += DEM_NL_W) {
                const uint32_t j = nl->j[k];
                double delx = 0.0, dely = 0.0, f1 = 0.0, f2 = 0.0, tor3 = 0.0;
                nl->is_touching[k] = (uint8_t)pair(
                    &s->law, &s->box, update_history, x[i], y[i], vx[i], vy[i], w[i], rad[i],
                    mass[i], driven[i], x[j], y[j], vx[j], vy[j], w[j], rad[j], mass[j], driven[j],
                    &nl->sx[k], &nl->sy[k], &delx, &dely, &f1, &f2, &tor3);
                if (!nl->is_touching[k]) {
                    nl->pf1[k] = nl->pf2[k] = nl->ptj[k] = 0.0;
                    continue;
                }
                fxi += f1;
                fyi += f2;
                tqi -= rad[i] * tor3;
                nl->pf1[k] = f1;
                nl->pf2[k] = f2;
                nl->ptj[k] = rad[j] * tor3;
                a[0] += f1 * delx;
                a[1] += f1 * dely;
                a[2] += f2 * delx;
                a[3] += f2 * dely;
                if (driven[i] | driven[j]) {
                    a[4] += f1 * delx;
                    a[5] += f1 * dely;
                    a[6] += f2 * delx;
                    a[7] += f2 * dely;
                }
            }
            for (int c = 0; c < 8; c++)
                acc[c][lane] = a[c];
            s->fx[i] = fxi;
            s->fy[i] = fyi;
            s->tq[i] = tqi;
        }
    }
}

static enum dem_kernel kernel = DEM_KERNEL_AUTO;

int dem_contact_kernel_available(enum dem_kernel k)
{
    switch (k) {
    case DEM_KERNEL_SCALAR:
        return 1;
    case DEM_KERNEL_AVX2:
        return dem_contact_avx2_available();
    case DEM_KERNEL_AVX512:
        return dem_contact_avx512_available();
    default:
        return 0;
    }
}

int dem_contact_kernel_parse(const char *name)
{
    static const char *const names[] = {"auto", "scalar", "avx2", "avx512"};
    for (int k = 0; k < 4; k++)
        if (strcmp(name, names[k]) == 0)
            return k; /* the order of enum dem_kernel */
    return -1;
}

enum dem_kernel dem_contact_kernel_select(enum dem_kernel k)
{
    if (k == DEM_KERNEL_AUTO) {
        const char *e = getenv("DEMQ_KERNEL");
        const int asked = e ? dem_contact_kernel_parse(e) : -1;
        if (asked > 0 && dem_contact_kernel_available((enum dem_kernel)asked))
            k = (enum dem_kernel)asked;
    }
    if (k == DEM_KERNEL_AUTO || !dem_contact_kernel_available(k))
        k = dem_contact_avx512_available()
                ? DEM_KERNEL_AVX512
                : (dem_contact_avx2_available() ? DEM_KERNEL_AVX2 : DEM_KERNEL_SCALAR);
    kernel = k;
    return k;
}

const char *dem_contact_kernel_name(void)
{
    if (kernel == DEM_KERNEL_AUTO)
        dem_contact_kernel_select(DEM_KERNEL_AUTO);
    return kernel == DEM_KERNEL_AVX512 ? "avx512" : (kernel == DEM_KERNEL_AVX2 ? "avx2" : "scalar");
}

/* columns p0..p1-1: the partners below each disk, in ascending row */
static void columns(struct dem_system *s, size_t p0, size_t p1)
{
    const struct dem_neigh *nl = &s->nl;
    double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;
    const size_t *restrict cf = nl->col_first;
    const uint32_t *restrict ck = nl->col_k;
    const double *restrict pf1 = nl->pf1, *restrict pf2 = nl->pf2, *restrict ptj = nl->ptj;
    for (size_t p = p0; p < p1; p++) {
        double a = fx[p], b = fy[p], c = tq[p];
        for (size_t q = cf[p]; q < cf[p + 1]; q++) {
            const uint32_t k = ck[q];
            a -= pf1[k];
            b -= pf2[k];
            c -= ptj[k];
        }
        fx[p] = a;
        fy[p] = b;
        tq[p] = c;
    }
}

static void rows(struct dem_system *s, enum dem_kernel k, int update_history, size_t b0, size_t b1,
                 double (*blk)[8][DEM_NL_W])
{
    if (k == DEM_KERNEL_AVX512)
        dem_contact_avx512_rows(s, update_history, b0, b1, blk);
    else if (k == DEM_KERNEL_AVX2)
        dem_contact_avx2_rows(s, update_history, b0, b1, blk);
    else
        rows_scalar(s, update_history, b0, b1, blk);
}

/* Slices of rows per stretch when one thread works rows and columns in turn (below). */
#define INTERLEAVE_SLICES (4 * DEM_VIRIAL_BLOCK)

/* This thread's share: records of all, then rows of whole blocks, then columns. A column only
 * takes entries of rows above its disk, so one thread alone works the rows and the columns
 * stretch by stretch, while the stretch's per-entry results are still in the cache (2-3% of
 * the force evaluation, measured); threads first all do their rows (the barrier), as their
 * columns take entries of other threads' rows. Either way every sum keeps its order. */
static void passes(struct dem_system *s, int update_history, double (*blk)[8][DEM_NL_W])
{
    size_t lo, hi;
    const enum dem_kernel k = kernel;
    if (k != DEM_KERNEL_SCALAR) {
        dem_par_range(s->n, DEM_NL_W, &lo, &hi);
        if (k == DEM_KERNEL_AVX512)
            dem_contact_avx512_pack(s, lo, hi);
        else
            dem_contact_avx2_pack(s, lo, hi);
        DEM_BARRIER;
    }
#ifdef _OPENMP
    const int alone = omp_get_num_threads() == 1;
#else
    const int alone = 1;
#endif
    if (alone) {
        const size_t n_slices = s->nl.n_slices;
        for (size_t b = 0; b < n_slices; b += INTERLEAVE_SLICES) {
            const size_t e = b + INTERLEAVE_SLICES < n_slices ? b + INTERLEAVE_SLICES : n_slices;
            rows(s, k, update_history, b, e, blk);
            columns(s, b * DEM_NL_W, e * DEM_NL_W < s->n ? e * DEM_NL_W : s->n);
        }
        return;
    }
    dem_par_range(s->nl.n_slices, DEM_VIRIAL_BLOCK, &lo, &hi);
    rows(s, k, update_history, lo, hi, blk);
    DEM_BARRIER;
    dem_par_range(s->n, DEM_NL_W, &lo, &hi);
    columns(s, lo, hi);
}

void dem_contact_forces(struct dem_system *s, int update_history)
{
    const size_t n = s->n;
    struct dem_neigh *nl = &s->nl;
    double *restrict fx = s->fx, *restrict fy = s->fy, *restrict tq = s->tq;

    if (kernel == DEM_KERNEL_AUTO)
        dem_contact_kernel_select(DEM_KERNEL_AUTO);
    const size_t n_blocks = (nl->n_slices + DEM_VIRIAL_BLOCK - 1) / DEM_VIRIAL_BLOCK;
    double(*blk)[8][DEM_NL_W] = (double(*)[8][DEM_NL_W])nl->vblk;
    DEM_RUN(s, passes(s, update_history, blk));

    /* the virial: block by block in order, each lane apart, then the lanes in order */
    double acc[8][DEM_NL_W] = {{0.0}};
    for (size_t k = 0; k < n_blocks; k++)
        for (int c = 0; c < 8; c++)
            for (int l = 0; l < DEM_NL_W; l++)
                acc[c][l] += blk[k][c][l];
    double sum[8];
    for (int c = 0; c < 8; c++) {
        sum[c] = acc[c][0];
        for (int l = 1; l < DEM_NL_W; l++)
            sum[c] += acc[c][l];
    }
    memcpy(s->virial, sum, sizeof s->virial);
    memcpy(s->virial_driven, sum + 4, sizeof s->virial_driven);

    const uint8_t *driven = s->is_driven;
    const double *mass = s->m;
    if (s->gx != 0.0 || s->gy != 0.0)
        for (size_t i = 0; i < n; i++)
            if (!driven[i]) {
                fx[i] += mass[i] * s->gx;
                fy[i] += mass[i] * s->gy;
            }
    if (s->damping > 0.0) {
        const double c = s->damping, *vx = s->vx, *vy = s->vy, *w = s->w, *rad = s->r;
        for (size_t i = 0; i < n; i++)
            if (!driven[i]) {
                fx[i] -= mass[i] * c * vx[i];
                fy[i] -= mass[i] * c * vy[i];
                tq[i] -= 0.5 * mass[i] * rad[i] * rad[i] * c * w[i];
            }
    }
}
