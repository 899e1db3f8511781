/* contact_avx2.c - pass 1 of the contact forces (contact.c) for CPUs with AVX2 (x86-64-v3:
 * Haswell, Zen and later): each slice of eight rows of the list (dem.h, struct dem_neigh) as
 * two halves of four rows, row i0 + l in lane l, slot by slot, each half up to its own longest
 * row. Every lane does the IEEE operations of pair() in contact.c in the same order (no FMA:
 * this file is compiled with -mno-fma and -ffp-contract=off), and every sum adds exact zeros
 * for the lanes that do not touch, so the result is the scalar kernel's bit for bit (and so
 * the AVX-512 kernel's).
 *
 * The partners' data come from the same 64-byte records as in the AVX-512 kernel (nl->rec:
 * x y vx vy w r m driven), each read as two halves and transposed four by four in registers.
 * AVX2 has no mask registers: masks are vectors of all-ones lanes, merges are blends, and a
 * masked sum adds (mask AND value), which is +0 where the mask is clear. Adding +0 changes no
 * sum here: every sum starts from +0 and so is never -0. No masked store is used (they are
 * slow on AMD CPUs); the last, partial half-slice goes through a padded copy.
 */
#include "contact_kernel.h"

#ifdef DEMQ_HAVE_AVX2
#include <immintrin.h>
#include <string.h>

/* stage A's results per slot (see dem_contact_avx2_rows) */
enum { G_DELX, G_DELY, G_R, G_RINV, G_RSQINV, G_VNR, G_VTR1, G_VTR2, G_MEFF, G_KNOV, G_RJ, G_N };
#define CHUNK 8 /* slots per stage: a slice has 3 to 5 */
#define H 4     /* lanes */

/* the level this file is compiled for (engine/CMakeLists.txt); clang 14 knows only the
 * level's features by name */
int dem_contact_avx2_available(void)
{
    __builtin_cpu_init();
#if defined(__clang__)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
           __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
#else
    return __builtin_cpu_supports("x86-64-v3");
#endif
}

/* r[l] (row l of a 4 x 4 matrix of doubles) becomes column l. */
static inline void transpose4(__m256d r[4])
{
    const __m256d t0 = _mm256_unpacklo_pd(r[0], r[1]), t1 = _mm256_unpackhi_pd(r[0], r[1]);
    const __m256d t2 = _mm256_unpacklo_pd(r[2], r[3]), t3 = _mm256_unpackhi_pd(r[2], r[3]);
    r[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
    r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
    r[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
    r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/* all-ones in the lanes of the four bytes d[0..3] that are not zero */
static inline __m256d flag_mask(const uint8_t *d)
{
    int32_t v;
    memcpy(&v, d, 4);
    const __m256i b = _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(v));
    return _mm256_castsi256_pd(
        _mm256_xor_si256(_mm256_cmpeq_epi64(b, _mm256_setzero_si256()), _mm256_set1_epi64x(-1)));
}

static inline __m256d and_pd(__m256d mask, __m256d v)
{
    return _mm256_and_pd(mask, v);
}

/* Packs x y vx vy w r m driven of particles lo..hi-1 into nl->rec, eight doubles each (the
 * layout of dem_contact_avx512_pack). */
void dem_contact_avx2_pack(const struct dem_system *s, size_t lo, size_t hi)
{
    double *rec = s->nl.rec;
    const size_t n = s->n;
    size_t i0 = lo;
    for (; i0 + H <= hi; i0 += H) {
        __m256d a[4] = {_mm256_loadu_pd(s->x + i0), _mm256_loadu_pd(s->y + i0),
                        _mm256_loadu_pd(s->vx + i0), _mm256_loadu_pd(s->vy + i0)};
        __m256d b[4] = {_mm256_loadu_pd(s->w + i0), _mm256_loadu_pd(s->r + i0),
                        _mm256_loadu_pd(s->m + i0),
                        _mm256_and_pd(flag_mask(s->is_driven + i0), _mm256_set1_pd(1.0))};
        transpose4(a);
        transpose4(b);
        for (int l = 0; l < H; l++) {
            _mm256_store_pd(rec + 8 * (i0 + (size_t)l), a[l]);
            _mm256_store_pd(rec + 8 * (i0 + (size_t)l) + 4, b[l]);
        }
    }
    for (; i0 < hi && i0 < n; i0++) {
        double *p = rec + 8 * i0;
        p[0] = s->x[i0];
        p[1] = s->y[i0];
        p[2] = s->vx[i0];
        p[3] = s->vy[i0];
        p[4] = s->w[i0];
        p[5] = s->r[i0];
        p[6] = s->m[i0];
        p[7] = s->is_driven[i0] ? 1.0 : 0.0;
    }
}

/* The row particles' data of one half-slice (four rows from i0), padded past n. */
struct rows4 {
    __m256d x, y, vx, vy, w, r, m, driven;
    size_t lanes;
};

static inline void load_rows4(const struct dem_system *s, size_t i0, struct rows4 *o)
{
    const size_t n = s->n;
    if (i0 + H <= n) {
        o->x = _mm256_loadu_pd(s->x + i0);
        o->y = _mm256_loadu_pd(s->y + i0);
        o->vx = _mm256_loadu_pd(s->vx + i0);
        o->vy = _mm256_loadu_pd(s->vy + i0);
        o->w = _mm256_loadu_pd(s->w + i0);
        o->r = _mm256_loadu_pd(s->r + i0);
        o->m = _mm256_loadu_pd(s->m + i0);
        o->driven = flag_mask(s->is_driven + i0);
        o->lanes = H;
        return;
    }
    /* the last half-slice: zeros past n, mass 1 (as the AVX-512 kernel's masked loads) */
    double b[7][H] = {{0.0}};
    uint8_t d[H] = {0};
    const size_t m = i0 < n ? n - i0 : 0;
    for (size_t l = 0; l < H; l++)
        b[6][l] = 1.0;
    for (size_t l = 0; l < m; l++) {
        b[0][l] = s->x[i0 + l];
        b[1][l] = s->y[i0 + l];
        b[2][l] = s->vx[i0 + l];
        b[3][l] = s->vy[i0 + l];
        b[4][l] = s->w[i0 + l];
        b[5][l] = s->r[i0 + l];
        b[6][l] = s->m[i0 + l];
        d[l] = s->is_driven[i0 + l];
    }
    o->x = _mm256_loadu_pd(b[0]);
    o->y = _mm256_loadu_pd(b[1]);
    o->vx = _mm256_loadu_pd(b[2]);
    o->vy = _mm256_loadu_pd(b[3]);
    o->w = _mm256_loadu_pd(b[4]);
    o->r = _mm256_loadu_pd(b[5]);
    o->m = _mm256_loadu_pd(b[6]);
    o->driven = flag_mask(d);
    o->lanes = m;
}

static inline void store_rows4(double *dst, size_t lanes, __m256d v)
{
    if (lanes == H) {
        _mm256_storeu_pd(dst, v);
        return;
    }
    double b[H];
    _mm256_storeu_pd(b, v);
    memcpy(dst, b, lanes * sizeof *b);
}

/* touch flags of four lanes as four bytes 0/1, from a movemask */
static const uint32_t touch_bytes[16] = {
    0x00000000, 0x00000001, 0x00000100, 0x00000101, 0x00010000, 0x00010001, 0x00010100, 0x00010101,
    0x01000000, 0x01000001, 0x01000100, 0x01000101, 0x01010000, 0x01010001, 0x01010100, 0x01010101};

/* One loop over the slices with the whole contact law inside, in registers: split into
 * functions it would spill them: the kernel is long because that is what makes it fast.
 * NOLINTNEXTLINE(readability-function-size) */
void dem_contact_avx2_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                           double (*blk)[8][DEM_NL_W])
{
    struct dem_neigh *nl = &s->nl;
    const struct dem_law law = s->law;
    const __m256d kn = _mm256_set1_pd(law.kn), kt = _mm256_set1_pd(law.kt);
    const __m256d gamman = _mm256_set1_pd(law.gamma_n), gammat = _mm256_set1_pd(law.gamma_t);
    const __m256d xmu = _mm256_set1_pd(law.mu), dt = _mm256_set1_pd(law.dt);
    const __m256d lx = _mm256_set1_pd(s->box.lx), ly = _mm256_set1_pd(s->box.ly);
    const __m256d hx = _mm256_set1_pd(0.5 * s->box.lx), hy = _mm256_set1_pd(0.5 * s->box.ly);
    const __m256d mhx = _mm256_set1_pd(-0.5 * s->box.lx), mhy = _mm256_set1_pd(-0.5 * s->box.ly);
    const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
    const __m256d sign = _mm256_set1_pd(-0.0),
                  abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffffLL));
    const __m256d ktinv = _mm256_set1_pd(1.0 / law.kt);

    const double *rec = nl->rec;
    /* Stage A of a chunk of slots: geometry and kinematics of every pair, into g (L1); stage B:
     * the forces from them (as in contact_avx512.c). */
    __m256d g[CHUNK][G_N];
    __m256d g_touch[CHUNK], g_dr[CHUNK];
    int g_any[CHUNK];
    for (size_t bb = b0; bb < b1; bb += DEM_VIRIAL_BLOCK) {
        const size_t b_end = bb + DEM_VIRIAL_BLOCK < b1 ? bb + DEM_VIRIAL_BLOCK : b1;
        for (size_t h = 0; h < DEM_NL_W; h += H) {
            __m256d a[8];
            for (int c = 0; c < 8; c++)
                a[c] = zero;
            for (size_t b = bb; b < b_end; b++) {
                const size_t i0 = b * DEM_NL_W + h;
                struct rows4 ri4;
                load_rows4(s, i0, &ri4);
                const __m256d xi = ri4.x, yi = ri4.y, vxi = ri4.vx, vyi = ri4.vy, wi = ri4.w;
                const __m256d ri = ri4.r, mi = ri4.m, di = ri4.driven;
                const __m128i len = _mm_loadu_si128((const __m128i *)(nl->len + i0));
                __m256d fxi = zero, fyi = zero, tqi = zero;
                /* the half's own length: past its longest row the slots are padding, whose
                 * entries are zero from the list's layout and stay so */
                uint32_t q_all = 0;
                for (size_t l = 0; l < H; l++)
                    q_all = nl->len[i0 + l] > q_all ? nl->len[i0 + l] : q_all;
                for (size_t c0 = 0; c0 < q_all; c0 += CHUNK) {
                    const size_t c_end = q_all - c0 < CHUNK ? q_all - c0 : CHUNK;
                    for (size_t c = 0; c < c_end; c++) {
                        const size_t q = c0 + c;
                        const size_t k0 = (nl->slice_first[b] + q) * DEM_NL_W + h;
                        const __m256d valid = _mm256_castsi256_pd(
                            _mm256_cvtepi32_epi64(_mm_cmpgt_epi32(len, _mm_set1_epi32((int)q))));
                        const uint32_t *jj = nl->j + k0;
                        __m256d lo4[4], hi4[4];
                        for (int l = 0; l < H; l++) {
                            lo4[l] = _mm256_load_pd(rec + 8 * (size_t)jj[l]);
                            hi4[l] = _mm256_load_pd(rec + 8 * (size_t)jj[l] + 4);
                        }
                        transpose4(lo4);
                        transpose4(hi4);
                        const __m256d xj = lo4[0], yj = lo4[1], vxj = lo4[2], vyj = lo4[3];
                        const __m256d wj = hi4[0], rj = hi4[1], mj = hi4[2];
                        const __m256d dj = _mm256_cmp_pd(hi4[3], zero, _CMP_NEQ_UQ);

                        __m256d delx = _mm256_sub_pd(xi, xj), dely = _mm256_sub_pd(yi, yj);
                        {
                            const __m256d px = _mm256_cmp_pd(delx, hx, _CMP_GT_OQ);
                            const __m256d nx = _mm256_cmp_pd(delx, mhx, _CMP_LT_OQ);
                            const __m256d py = _mm256_cmp_pd(dely, hy, _CMP_GT_OQ);
                            const __m256d ny = _mm256_cmp_pd(dely, mhy, _CMP_LT_OQ);
                            delx = _mm256_blendv_pd(
                                _mm256_blendv_pd(delx, _mm256_add_pd(delx, lx), nx),
                                _mm256_sub_pd(delx, lx), px);
                            dely = _mm256_blendv_pd(
                                _mm256_blendv_pd(dely, _mm256_add_pd(dely, ly), ny),
                                _mm256_sub_pd(dely, ly), py);
                        }
                        const __m256d rsq =
                            _mm256_add_pd(_mm256_mul_pd(delx, delx), _mm256_mul_pd(dely, dely));
                        const __m256d radsum = _mm256_add_pd(ri, rj);
                        const __m256d touch = _mm256_and_pd(
                            valid, _mm256_cmp_pd(rsq, _mm256_mul_pd(radsum, radsum), _CMP_LT_OQ));
                        g_touch[c] = touch;
                        g_dr[c] = _mm256_and_pd(touch, _mm256_or_pd(di, dj));
                        g_any[c] = _mm256_movemask_pd(touch);
                        if (!g_any[c])
                            continue;
                        const __m256d r = _mm256_sqrt_pd(rsq);
                        const __m256d rsqinv = _mm256_div_pd(one, rsq);
                        const __m256d rinv = _mm256_mul_pd(r, rsqinv);

                        const __m256d vr1 = _mm256_sub_pd(vxi, vxj), vr2 = _mm256_sub_pd(vyi, vyj);
                        const __m256d vnr = _mm256_mul_pd(
                            _mm256_add_pd(_mm256_mul_pd(vr1, delx), _mm256_mul_pd(vr2, dely)),
                            rsqinv);
                        const __m256d vn1 = _mm256_mul_pd(delx, vnr),
                                      vn2 = _mm256_mul_pd(dely, vnr);
                        const __m256d vt1 = _mm256_sub_pd(vr1, vn1), vt2 = _mm256_sub_pd(vr2, vn2);
                        const __m256d wr3 = _mm256_mul_pd(
                            _mm256_add_pd(_mm256_mul_pd(ri, wi), _mm256_mul_pd(rj, wj)), rinv);

                        __m256d meff = _mm256_div_pd(_mm256_mul_pd(mi, mj), _mm256_add_pd(mi, mj));
                        meff = _mm256_blendv_pd(meff, mj, di);
                        meff = _mm256_blendv_pd(meff, mi, dj);

                        g[c][G_DELX] = delx;
                        g[c][G_DELY] = dely;
                        g[c][G_R] = r;
                        g[c][G_RINV] = rinv;
                        g[c][G_RSQINV] = rsqinv;
                        g[c][G_VNR] = vnr;
                        g[c][G_VTR1] = _mm256_add_pd(vt1, _mm256_mul_pd(dely, wr3));
                        g[c][G_VTR2] = _mm256_sub_pd(vt2, _mm256_mul_pd(delx, wr3));
                        g[c][G_MEFF] = meff;
                        g[c][G_KNOV] = _mm256_mul_pd(kn, _mm256_sub_pd(radsum, r));
                        g[c][G_RJ] = rj;
                    }
                    for (size_t c = 0; c < c_end; c++) {
                        const size_t k0 = (nl->slice_first[b] + c0 + c) * DEM_NL_W + h;
                        if (!g_any[c]) {
                            _mm256_store_pd(nl->sx + k0, zero);
                            _mm256_store_pd(nl->sy + k0, zero);
                            _mm256_store_pd(nl->pf1 + k0, zero);
                            _mm256_store_pd(nl->pf2 + k0, zero);
                            _mm256_store_pd(nl->ptj + k0, zero);
                            memset(nl->is_touching + k0, 0, H);
                            continue;
                        }
                        const __m256d touch = g_touch[c];
                        const __m256d delx = g[c][G_DELX], dely = g[c][G_DELY], r = g[c][G_R];
                        const __m256d rinv = g[c][G_RINV], rsqinv = g[c][G_RSQINV];
                        const __m256d vnr = g[c][G_VNR], vtr1 = g[c][G_VTR1];
                        const __m256d vtr2 = g[c][G_VTR2], meff = g[c][G_MEFF];

                        const __m256d damp = _mm256_mul_pd(_mm256_mul_pd(meff, gamman), vnr);
                        const __m256d ccel = _mm256_sub_pd(_mm256_mul_pd(g[c][G_KNOV], rinv), damp);

                        __m256d s1 = _mm256_load_pd(nl->sx + k0), s2 = _mm256_load_pd(nl->sy + k0);
                        if (update_history) {
                            s1 = _mm256_add_pd(s1, _mm256_mul_pd(vtr1, dt));
                            s2 = _mm256_add_pd(s2, _mm256_mul_pd(vtr2, dt));
                        }
                        /* LAMMPS's shrmag is |s| before the projection */
                        const __m256d s1_adv = s1, s2_adv = s2;
                        const __m256d rsht = _mm256_mul_pd(
                            _mm256_add_pd(_mm256_mul_pd(s1, delx), _mm256_mul_pd(s2, dely)),
                            rsqinv);
                        if (update_history) {
                            s1 = _mm256_sub_pd(s1, _mm256_mul_pd(rsht, delx));
                            s2 = _mm256_sub_pd(s2, _mm256_mul_pd(rsht, dely));
                        }

                        const __m256d mg = _mm256_mul_pd(meff, gammat);
                        const __m256d mgv1 = _mm256_mul_pd(mg, vtr1),
                                      mgv2 = _mm256_mul_pd(mg, vtr2);
                        __m256d fs1 =
                            _mm256_xor_pd(_mm256_add_pd(_mm256_mul_pd(kt, s1), mgv1), sign);
                        __m256d fs2 =
                            _mm256_xor_pd(_mm256_add_pd(_mm256_mul_pd(kt, s2), mgv2), sign);
                        const __m256d fs2sq =
                            _mm256_add_pd(_mm256_mul_pd(fs1, fs1), _mm256_mul_pd(fs2, fs2));
                        const __m256d fn =
                            _mm256_mul_pd(xmu, _mm256_and_pd(abs_mask, _mm256_mul_pd(ccel, r)));
                        const __m256d slide = _mm256_and_pd(
                            touch, _mm256_cmp_pd(fs2sq, _mm256_mul_pd(fn, fn), _CMP_GT_OQ));
                        if (_mm256_movemask_pd(slide)) {
                            const __m256d shrmag2 = _mm256_add_pd(_mm256_mul_pd(s1_adv, s1_adv),
                                                                  _mm256_mul_pd(s2_adv, s2_adv));
                            const __m256d nz =
                                _mm256_and_pd(slide, _mm256_cmp_pd(shrmag2, zero, _CMP_NEQ_UQ));
                            const __m256d z = _mm256_andnot_pd(nz, slide);
                            const __m256d ratio = _mm256_div_pd(fn, _mm256_sqrt_pd(fs2sq));
                            const __m256d t1 = _mm256_mul_pd(mgv1, ktinv),
                                          t2 = _mm256_mul_pd(mgv2, ktinv);
                            s1 = _mm256_blendv_pd(
                                s1, _mm256_sub_pd(_mm256_mul_pd(ratio, _mm256_add_pd(s1, t1)), t1),
                                nz);
                            s2 = _mm256_blendv_pd(
                                s2, _mm256_sub_pd(_mm256_mul_pd(ratio, _mm256_add_pd(s2, t2)), t2),
                                nz);
                            fs1 = _mm256_blendv_pd(fs1, _mm256_mul_pd(fs1, ratio), nz);
                            fs2 = _mm256_blendv_pd(fs2, _mm256_mul_pd(fs2, ratio), nz);
                            fs1 = _mm256_andnot_pd(z, fs1);
                            fs2 = _mm256_andnot_pd(z, fs2);
                        }
                        _mm256_store_pd(nl->sx + k0, and_pd(touch, s1));
                        _mm256_store_pd(nl->sy + k0, and_pd(touch, s2));
                        memcpy(nl->is_touching + k0, &touch_bytes[g_any[c]], H);

                        const __m256d f1 = _mm256_add_pd(_mm256_mul_pd(delx, ccel), fs1);
                        const __m256d f2 = _mm256_add_pd(_mm256_mul_pd(dely, ccel), fs2);
                        const __m256d tor3 =
                            _mm256_mul_pd(rinv, _mm256_sub_pd(_mm256_mul_pd(delx, fs2),
                                                              _mm256_mul_pd(dely, fs1)));
                        fxi = _mm256_add_pd(fxi, and_pd(touch, f1));
                        fyi = _mm256_add_pd(fyi, and_pd(touch, f2));
                        tqi = _mm256_sub_pd(tqi, and_pd(touch, _mm256_mul_pd(ri, tor3)));
                        _mm256_store_pd(nl->pf1 + k0, and_pd(touch, f1));
                        _mm256_store_pd(nl->pf2 + k0, and_pd(touch, f2));
                        _mm256_store_pd(nl->ptj + k0,
                                        and_pd(touch, _mm256_mul_pd(g[c][G_RJ], tor3)));

                        const __m256d wxx = and_pd(touch, _mm256_mul_pd(f1, delx));
                        const __m256d wxy = and_pd(touch, _mm256_mul_pd(f1, dely));
                        const __m256d wyx = and_pd(touch, _mm256_mul_pd(f2, delx));
                        const __m256d wyy = and_pd(touch, _mm256_mul_pd(f2, dely));
                        a[0] = _mm256_add_pd(a[0], wxx);
                        a[1] = _mm256_add_pd(a[1], wxy);
                        a[2] = _mm256_add_pd(a[2], wyx);
                        a[3] = _mm256_add_pd(a[3], wyy);
                        const __m256d dr = g_dr[c];
                        if (_mm256_movemask_pd(dr)) {
                            a[4] = _mm256_add_pd(a[4], and_pd(dr, wxx));
                            a[5] = _mm256_add_pd(a[5], and_pd(dr, wxy));
                            a[6] = _mm256_add_pd(a[6], and_pd(dr, wyx));
                            a[7] = _mm256_add_pd(a[7], and_pd(dr, wyy));
                        }
                    }
                }
                if (ri4.lanes) {
                    store_rows4(s->fx + i0, ri4.lanes, fxi);
                    store_rows4(s->fy + i0, ri4.lanes, fyi);
                    store_rows4(s->tq + i0, ri4.lanes, tqi);
                }
            }
            for (int c = 0; c < 8; c++)
                _mm256_storeu_pd(blk[bb / DEM_VIRIAL_BLOCK][c] + h, a[c]);
        }
    }
}

#else /* built without AVX2 support in the compiler */

int dem_contact_avx2_available(void)
{
    return 0;
}

void dem_contact_avx2_pack(const struct dem_system *s, size_t lo, size_t hi)
{
    (void)s;
    (void)lo;
    (void)hi;
}

void dem_contact_avx2_rows(struct dem_system *s, int update_history, size_t b0, size_t b1,
                           double (*blk)[8][DEM_NL_W])
{
    (void)s;
    (void)update_history;
    (void)b0;
    (void)b1;
    (void)blk;
}

#endif
