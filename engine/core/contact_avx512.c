/* contact_avx512.c - pass 1 of the contact forces (contact.c) for CPUs with AVX-512 F, CD,
 * DQ, BW and VL (x86-64-v4): one slice of eight rows of the list (dem.h, struct dem_neigh) at a
 * time, row i0 + l in lane l, slot by slot. Every lane does the IEEE operations of pair() in
 * contact.c in the same order (no FMA: the engine is built with -ffp-contract=off), and every sum
 * is masked to the touching lanes, so the result is the scalar kernel's, bit for bit.
 *
 * The partners' data are fetched as one 64-byte record per particle (nl->rec: x y vx vy w r m
 * driven, packed at the start of each evaluation) and transposed in registers: eight loads
 * and 24 shuffles per slot instead of eight gathers, which are slow on the CPUs this runs on.
 */
#include "contact_kernel.h"

#ifdef DEMQ_HAVE_AVX512
#include <immintrin.h>
#include <string.h>

/* stage A's results per slot (see dem_contact_avx512_rows) */
enum { G_DELX, G_DELY, G_R, G_RINV, G_RSQINV, G_VNR, G_VTR1, G_VTR2, G_MEFF, G_KNOV, G_RJ, G_N };
#define CHUNK 16 /* slots per stage: a slice has 3 to 5, a chunk's results stay in L1 */

/* the level this file is compiled for (engine/CMakeLists.txt); clang 14 knows only the
 * level's features by name */
int dem_contact_avx512_available(void)
{
    __builtin_cpu_init();
#if defined(__clang__)
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512cd") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vl");
#else
    return __builtin_cpu_supports("x86-64-v4");
#endif
}

/* r[l] (row l of an 8 x 8 matrix of doubles) becomes column l. */
static inline void transpose8(__m512d r[8])
{
    __m512d t[8], u[8];
    for (int a = 0; a < 4; a++) {
        t[2 * a] = _mm512_unpacklo_pd(r[2 * a], r[2 * a + 1]);
        t[2 * a + 1] = _mm512_unpackhi_pd(r[2 * a], r[2 * a + 1]);
    }
    /* t[0]: (r0[0] r1[0]) (r0[2] r1[2]) (r0[4] r1[4]) (r0[6] r1[6]); t[1] the odd columns */
    for (int o = 0; o < 2; o++) {
        u[0 + o] = _mm512_shuffle_f64x2(t[0 + o], t[2 + o], 0x88);
        u[2 + o] = _mm512_shuffle_f64x2(t[0 + o], t[2 + o], 0xDD);
        u[4 + o] = _mm512_shuffle_f64x2(t[4 + o], t[6 + o], 0x88);
        u[6 + o] = _mm512_shuffle_f64x2(t[4 + o], t[6 + o], 0xDD);
    }
    for (int o = 0; o < 2; o++) {
        r[0 + o] = _mm512_shuffle_f64x2(u[0 + o], u[4 + o], 0x88);
        r[4 + o] = _mm512_shuffle_f64x2(u[0 + o], u[4 + o], 0xDD);
        r[2 + o] = _mm512_shuffle_f64x2(u[2 + o], u[6 + o], 0x88);
        r[6 + o] = _mm512_shuffle_f64x2(u[2 + o], u[6 + o], 0xDD);
    }
}

static inline __mmask8 driven_mask(const uint8_t *d, size_t i0, size_t n)
{
    uint64_t v = 0;
    if (n - i0 >= 8) /* one 8-byte load: a copy of fewer bytes could not be forwarded */
        memcpy(&v, d + i0, 8);
    else
        memcpy(&v, d + i0, n - i0);
    return (__mmask8)_mm_test_epi8_mask(_mm_set_epi64x(0, (long long)v),
                                        _mm_set_epi64x(0, (long long)v));
}

/* Packs x y vx vy w r m driven of particles lo..hi-1 (lo a multiple of 8) into nl->rec, eight
 * doubles each. */
void dem_contact_avx512_pack(const struct dem_system *s, size_t lo, size_t hi)
{
    double *rec = s->nl.rec;
    const size_t n = s->n;
    for (size_t i0 = lo; i0 < hi; i0 += 8) {
        const __mmask8 vm = n - i0 >= 8 ? 0xFF : (__mmask8)((1u << (n - i0)) - 1);
        __m512d r[8];
        r[0] = _mm512_maskz_loadu_pd(vm, s->x + i0);
        r[1] = _mm512_maskz_loadu_pd(vm, s->y + i0);
        r[2] = _mm512_maskz_loadu_pd(vm, s->vx + i0);
        r[3] = _mm512_maskz_loadu_pd(vm, s->vy + i0);
        r[4] = _mm512_maskz_loadu_pd(vm, s->w + i0);
        r[5] = _mm512_maskz_loadu_pd(vm, s->r + i0);
        r[6] = _mm512_maskz_loadu_pd(vm, s->m + i0);
        r[7] = _mm512_maskz_mov_pd(driven_mask(s->is_driven, i0, n), _mm512_set1_pd(1.0));
        transpose8(r);
        for (int l = 0; l < 8; l++)
            _mm512_store_pd(rec + 8 * (i0 + (size_t)l), r[l]);
    }
}

/* One loop over the slices with the whole contact law inside, in registers: split into
 * functions it would spill them: the kernel is long because that is what makes it fast.
 * NOLINTNEXTLINE(readability-function-size) */
void dem_contact_avx512_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                             double (*blk)[8][DEM_NL_W])
{
    struct dem_neigh *nl = &s->nl;
    const size_t n = s->n;
    const struct dem_law law = s->law;
    const __m512d kn = _mm512_set1_pd(law.kn), kt = _mm512_set1_pd(law.kt);
    const __m512d gamman = _mm512_set1_pd(law.gamma_n), gammat = _mm512_set1_pd(law.gamma_t);
    const __m512d xmu = _mm512_set1_pd(law.mu), dt = _mm512_set1_pd(law.dt);
    const __m512d lx = _mm512_set1_pd(s->box.lx), ly = _mm512_set1_pd(s->box.ly);
    const __m512d hx = _mm512_set1_pd(0.5 * s->box.lx), hy = _mm512_set1_pd(0.5 * s->box.ly);
    const __m512d mhx = _mm512_set1_pd(-0.5 * s->box.lx), mhy = _mm512_set1_pd(-0.5 * s->box.ly);
    const __m512d one = _mm512_set1_pd(1.0), zero = _mm512_setzero_pd();
    const __m512d sign = _mm512_set1_pd(-0.0);
    const __m512d ktinv = _mm512_set1_pd(1.0 / law.kt);
    const __m128i ones8 = _mm_set1_epi8(1);
    __m512d a[8]; /* zeroed at each block's first slice (b0 is one) */
    for (int c = 0; c < 8; c++)
        a[c] = zero;

    const double *rec = nl->rec;
    /* Stage A of a chunk of slots: geometry and kinematics of every pair, into g (L1); stage B:
     * the forces from them. The same operations in the same order as one pass, but each
     * stage's dependency chain is half as long, so the core overlaps more slots. */
    __m512d g[CHUNK][G_N];
    __mmask8 g_touch[CHUNK], g_dr[CHUNK];
    for (size_t bb = b0; bb < b1; bb += DEM_VIRIAL_BLOCK) {
        for (int c = 0; c < 8; c++)
            a[c] = zero;
        const size_t b_end = bb + DEM_VIRIAL_BLOCK < b1 ? bb + DEM_VIRIAL_BLOCK : b1;
        for (size_t b = bb; b < b_end; b++) {
            const size_t i0 = b * DEM_NL_W;
            const __mmask8 vm = n - i0 >= 8 ? 0xFF : (__mmask8)((1u << (n - i0)) - 1);
            const __m512d xi = _mm512_maskz_loadu_pd(vm, s->x + i0);
            const __m512d yi = _mm512_maskz_loadu_pd(vm, s->y + i0);
            const __m512d vxi = _mm512_maskz_loadu_pd(vm, s->vx + i0);
            const __m512d vyi = _mm512_maskz_loadu_pd(vm, s->vy + i0);
            const __m512d wi = _mm512_maskz_loadu_pd(vm, s->w + i0);
            const __m512d ri = _mm512_maskz_loadu_pd(vm, s->r + i0);
            const __m512d mi = _mm512_mask_loadu_pd(one, vm, s->m + i0);
            const __mmask8 di = driven_mask(s->is_driven, i0, n);
            const __m256i len = _mm256_loadu_si256((const __m256i *)(nl->len + i0));
            __m512d fxi = zero, fyi = zero, tqi = zero;
            const size_t q_all = nl->slice_first[b + 1] - nl->slice_first[b];
            for (size_t c0 = 0; c0 < q_all; c0 += CHUNK) {
                const size_t c_end = q_all - c0 < CHUNK ? q_all - c0 : CHUNK;
                for (size_t c = 0; c < c_end; c++) {
                    const size_t q = c0 + c;
                    const size_t k0 = (nl->slice_first[b] + q) * DEM_NL_W;
                    const __mmask8 valid =
                        vm & _mm256_cmpgt_epu32_mask(len, _mm256_set1_epi32((int)q));
                    const uint32_t *jj = nl->j + k0;
                    __m512d rj8[8];
                    for (int l = 0; l < 8; l++)
                        rj8[l] = _mm512_load_pd(rec + 8 * (size_t)jj[l]);
                    transpose8(rj8);
                    const __m512d xj = rj8[0], yj = rj8[1], vxj = rj8[2], vyj = rj8[3], wj = rj8[4],
                                  rj = rj8[5], mj = rj8[6];
                    const __mmask8 dj = _mm512_cmp_pd_mask(rj8[7], zero, _CMP_NEQ_UQ);

                    __m512d delx = _mm512_sub_pd(xi, xj), dely = _mm512_sub_pd(yi, yj);
                    {
                        const __mmask8 px = _mm512_cmp_pd_mask(delx, hx, _CMP_GT_OQ);
                        const __mmask8 nx = _mm512_cmp_pd_mask(delx, mhx, _CMP_LT_OQ);
                        const __mmask8 py = _mm512_cmp_pd_mask(dely, hy, _CMP_GT_OQ);
                        const __mmask8 ny = _mm512_cmp_pd_mask(dely, mhy, _CMP_LT_OQ);
                        delx = _mm512_mask_sub_pd(delx, px, delx, lx);
                        delx = _mm512_mask_add_pd(delx, nx & (__mmask8)~px, delx, lx);
                        dely = _mm512_mask_sub_pd(dely, py, dely, ly);
                        dely = _mm512_mask_add_pd(dely, ny & (__mmask8)~py, dely, ly);
                    }
                    const __m512d rsq =
                        _mm512_add_pd(_mm512_mul_pd(delx, delx), _mm512_mul_pd(dely, dely));
                    const __m512d radsum = _mm512_add_pd(ri, rj);
                    const __mmask8 touch =
                        valid & _mm512_cmp_pd_mask(rsq, _mm512_mul_pd(radsum, radsum), _CMP_LT_OQ);
                    g_touch[c] = touch;
                    g_dr[c] = touch & (di | dj);
                    if (!touch)
                        continue;
                    const __m512d r = _mm512_sqrt_pd(rsq);
                    const __m512d rsqinv = _mm512_div_pd(one, rsq);
                    const __m512d rinv = _mm512_mul_pd(r, rsqinv);

                    const __m512d vr1 = _mm512_sub_pd(vxi, vxj), vr2 = _mm512_sub_pd(vyi, vyj);
                    const __m512d vnr = _mm512_mul_pd(
                        _mm512_add_pd(_mm512_mul_pd(vr1, delx), _mm512_mul_pd(vr2, dely)), rsqinv);
                    const __m512d vn1 = _mm512_mul_pd(delx, vnr), vn2 = _mm512_mul_pd(dely, vnr);
                    const __m512d vt1 = _mm512_sub_pd(vr1, vn1), vt2 = _mm512_sub_pd(vr2, vn2);
                    const __m512d wr3 = _mm512_mul_pd(
                        _mm512_add_pd(_mm512_mul_pd(ri, wi), _mm512_mul_pd(rj, wj)), rinv);

                    __m512d meff = _mm512_div_pd(_mm512_mul_pd(mi, mj), _mm512_add_pd(mi, mj));
                    meff = _mm512_mask_mov_pd(meff, di, mj);
                    meff = _mm512_mask_mov_pd(meff, dj, mi);

                    g[c][G_DELX] = delx;
                    g[c][G_DELY] = dely;
                    g[c][G_R] = r;
                    g[c][G_RINV] = rinv;
                    g[c][G_RSQINV] = rsqinv;
                    g[c][G_VNR] = vnr;
                    g[c][G_VTR1] = _mm512_add_pd(vt1, _mm512_mul_pd(dely, wr3));
                    g[c][G_VTR2] = _mm512_sub_pd(vt2, _mm512_mul_pd(delx, wr3));
                    g[c][G_MEFF] = meff;
                    g[c][G_KNOV] = _mm512_mul_pd(kn, _mm512_sub_pd(radsum, r));
                    g[c][G_RJ] = rj;
                }
                for (size_t c = 0; c < c_end; c++) {
                    const size_t k0 = (nl->slice_first[b] + c0 + c) * DEM_NL_W;
                    const __mmask8 touch = g_touch[c];
                    if (!touch) {
                        _mm512_store_pd(nl->sx + k0, zero);
                        _mm512_store_pd(nl->sy + k0, zero);
                        _mm512_store_pd(nl->pf1 + k0, zero);
                        _mm512_store_pd(nl->pf2 + k0, zero);
                        _mm512_store_pd(nl->ptj + k0, zero);
                        _mm_storel_epi64((__m128i *)(nl->is_touching + k0), _mm_setzero_si128());
                        continue;
                    }
                    const __m512d delx = g[c][G_DELX], dely = g[c][G_DELY], r = g[c][G_R];
                    const __m512d rinv = g[c][G_RINV], rsqinv = g[c][G_RSQINV];
                    const __m512d vnr = g[c][G_VNR], vtr1 = g[c][G_VTR1], vtr2 = g[c][G_VTR2];
                    const __m512d meff = g[c][G_MEFF];

                    const __m512d damp = _mm512_mul_pd(_mm512_mul_pd(meff, gamman), vnr);
                    const __m512d ccel = _mm512_sub_pd(_mm512_mul_pd(g[c][G_KNOV], rinv), damp);

                    __m512d s1 = _mm512_load_pd(nl->sx + k0), s2 = _mm512_load_pd(nl->sy + k0);
                    if (update_history) {
                        s1 = _mm512_add_pd(s1, _mm512_mul_pd(vtr1, dt));
                        s2 = _mm512_add_pd(s2, _mm512_mul_pd(vtr2, dt));
                    }
                    /* LAMMPS's shrmag is |s| before the projection */
                    const __m512d s1_adv = s1, s2_adv = s2;
                    const __m512d rsht = _mm512_mul_pd(
                        _mm512_add_pd(_mm512_mul_pd(s1, delx), _mm512_mul_pd(s2, dely)), rsqinv);
                    if (update_history) {
                        s1 = _mm512_sub_pd(s1, _mm512_mul_pd(rsht, delx));
                        s2 = _mm512_sub_pd(s2, _mm512_mul_pd(rsht, dely));
                    }

                    const __m512d mg = _mm512_mul_pd(meff, gammat);
                    const __m512d mgv1 = _mm512_mul_pd(mg, vtr1), mgv2 = _mm512_mul_pd(mg, vtr2);
                    __m512d fs1 = _mm512_xor_pd(_mm512_add_pd(_mm512_mul_pd(kt, s1), mgv1), sign);
                    __m512d fs2 = _mm512_xor_pd(_mm512_add_pd(_mm512_mul_pd(kt, s2), mgv2), sign);
                    const __m512d fs2sq =
                        _mm512_add_pd(_mm512_mul_pd(fs1, fs1), _mm512_mul_pd(fs2, fs2));
                    const __m512d fn = _mm512_mul_pd(xmu, _mm512_abs_pd(_mm512_mul_pd(ccel, r)));
                    const __mmask8 slide =
                        touch & _mm512_cmp_pd_mask(fs2sq, _mm512_mul_pd(fn, fn), _CMP_GT_OQ);
                    if (slide) {
                        const __m512d shrmag2 = _mm512_add_pd(_mm512_mul_pd(s1_adv, s1_adv),
                                                              _mm512_mul_pd(s2_adv, s2_adv));
                        const __mmask8 nz = slide & _mm512_cmp_pd_mask(shrmag2, zero, _CMP_NEQ_UQ);
                        const __mmask8 z = slide & (__mmask8)~nz;
                        const __m512d ratio = _mm512_div_pd(fn, _mm512_sqrt_pd(fs2sq));
                        const __m512d t1 = _mm512_mul_pd(mgv1, ktinv),
                                      t2 = _mm512_mul_pd(mgv2, ktinv);
                        s1 = _mm512_mask_sub_pd(s1, nz, _mm512_mul_pd(ratio, _mm512_add_pd(s1, t1)),
                                                t1);
                        s2 = _mm512_mask_sub_pd(s2, nz, _mm512_mul_pd(ratio, _mm512_add_pd(s2, t2)),
                                                t2);
                        fs1 = _mm512_mask_mul_pd(fs1, nz, fs1, ratio);
                        fs2 = _mm512_mask_mul_pd(fs2, nz, fs2, ratio);
                        fs1 = _mm512_mask_mov_pd(fs1, z, zero);
                        fs2 = _mm512_mask_mov_pd(fs2, z, zero);
                    }
                    _mm512_store_pd(nl->sx + k0, _mm512_maskz_mov_pd(touch, s1));
                    _mm512_store_pd(nl->sy + k0, _mm512_maskz_mov_pd(touch, s2));
                    _mm_storel_epi64((__m128i *)(nl->is_touching + k0),
                                     _mm_maskz_mov_epi8(touch, ones8));

                    const __m512d f1 = _mm512_add_pd(_mm512_mul_pd(delx, ccel), fs1);
                    const __m512d f2 = _mm512_add_pd(_mm512_mul_pd(dely, ccel), fs2);
                    const __m512d tor3 = _mm512_mul_pd(
                        rinv, _mm512_sub_pd(_mm512_mul_pd(delx, fs2), _mm512_mul_pd(dely, fs1)));
                    fxi = _mm512_mask_add_pd(fxi, touch, fxi, f1);
                    fyi = _mm512_mask_add_pd(fyi, touch, fyi, f2);
                    tqi = _mm512_mask_sub_pd(tqi, touch, tqi, _mm512_mul_pd(ri, tor3));
                    _mm512_store_pd(nl->pf1 + k0, _mm512_maskz_mov_pd(touch, f1));
                    _mm512_store_pd(nl->pf2 + k0, _mm512_maskz_mov_pd(touch, f2));
                    _mm512_store_pd(nl->ptj + k0,
                                    _mm512_maskz_mov_pd(touch, _mm512_mul_pd(g[c][G_RJ], tor3)));

                    const __m512d wxx = _mm512_mul_pd(f1, delx), wxy = _mm512_mul_pd(f1, dely);
                    const __m512d wyx = _mm512_mul_pd(f2, delx), wyy = _mm512_mul_pd(f2, dely);
                    a[0] = _mm512_mask_add_pd(a[0], touch, a[0], wxx);
                    a[1] = _mm512_mask_add_pd(a[1], touch, a[1], wxy);
                    a[2] = _mm512_mask_add_pd(a[2], touch, a[2], wyx);
                    a[3] = _mm512_mask_add_pd(a[3], touch, a[3], wyy);
                    const __mmask8 dr = g_dr[c];
                    if (dr) {
                        a[4] = _mm512_mask_add_pd(a[4], dr, a[4], wxx);
                        a[5] = _mm512_mask_add_pd(a[5], dr, a[5], wxy);
                        a[6] = _mm512_mask_add_pd(a[6], dr, a[6], wyx);
                        a[7] = _mm512_mask_add_pd(a[7], dr, a[7], wyy);
                    }
                }
            }
            _mm512_mask_storeu_pd(s->fx + i0, vm, fxi);
            _mm512_mask_storeu_pd(s->fy + i0, vm, fyi);
            _mm512_mask_storeu_pd(s->tq + i0, vm, tqi);
        }
        for (int c = 0; c < 8; c++)
            _mm512_storeu_pd(blk[bb / DEM_VIRIAL_BLOCK][c], a[c]);
    }
}

#else /* built without AVX-512 support in the compiler */

int dem_contact_avx512_available(void)
{
    return 0;
}

void dem_contact_avx512_pack(const struct dem_system *s, size_t lo, size_t hi)
{
    (void)s;
    (void)lo;
    (void)hi;
}

void dem_contact_avx512_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                             double (*blk)[8][DEM_NL_W])
{
    (void)s;
    (void)update_history;
    (void)b0;
    (void)b1;
    (void)blk;
}

#endif
