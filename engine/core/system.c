/* system.c - the particle system's lifetime: allocation, validation and set-up, and the
 * velocity-Verlet step that ties integrate.c, neigh.c and contact.c together.
 * It does not know any protocol: protocols call the step's parts themselves. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core_internal.h"
#include "par.h"

int dem_system_init(struct dem_system *s, size_t n)
{
    memset(s, 0, sizeof *s);
    if (n == 0 || n > UINT32_MAX - 1) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot make a system of %zu particles", n);
        return DEM_EINVAL;
    }
    s->n = n;
    double **d[] = {&s->x,  &s->y, &s->vx, &s->vy,   &s->w,    &s->fx, &s->fy,
                    &s->tq, &s->r, &s->m,  &s->dtfm, &s->dtir, &s->dtv};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        *d[k] = calloc(n, sizeof(double));
    s->ix = calloc(n, sizeof(int32_t));
    s->iy = calloc(n, sizeof(int32_t));
    s->id = calloc(n, sizeof(int64_t));
    s->type = calloc(n, sizeof(int32_t));
    s->is_driven = calloc(n, 1);
    int ok = s->ix && s->iy && s->id && s->type && s->is_driven;
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        ok = ok && *d[k];
    if (!ok) {
        dem_system_release(s);
        snprintf(s->errmsg, sizeof s->errmsg, "cannot allocate %zu particles", n);
        return DEM_ENOMEM;
    }
    for (size_t i = 0; i < n; i++) {
        s->id[i] = (int64_t)i + 1;
        s->type[i] = 1;
    }
    return DEM_OK;
}

void dem_system_release(struct dem_system *s)
{
    void *p[] = {s->x, s->y,    s->vx,   s->vy,  s->w,  s->fx, s->fy, s->tq,   s->r,
                 s->m, s->dtfm, s->dtir, s->dtv, s->ix, s->iy, s->id, s->type, s->is_driven};
    for (size_t k = 0; k < sizeof p / sizeof p[0]; k++)
        free(p[k]);
    dem_neigh_release(&s->nl);
    char msg[sizeof s->errmsg];
    memcpy(msg, s->errmsg, sizeof msg);
    memset(s, 0, sizeof *s);
    memcpy(s->errmsg, msg, sizeof msg);
}

static int validate(struct dem_system *s, double skin)
{
    const struct dem_box *b = &s->box;
    if (dem_law_check(&s->law)) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "invalid contact law (kn %g, kt %g, gamma %g/%g, mu %g, dt %g)", s->law.kn,
                 s->law.kt, s->law.gamma_n, s->law.gamma_t, s->law.mu, s->law.dt);
        return DEM_EINVAL;
    }
    if (!isfinite(skin) || skin <= 0.0) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid neighbour skin %g", skin);
        return DEM_EINVAL;
    }
    if (!isfinite(b->xlo) || !isfinite(b->ylo) || !(b->lx > 0.0) || !(b->ly > 0.0) ||
        !isfinite(b->lx) || !isfinite(b->ly)) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid box (%g, %g) + (%g, %g)", b->xlo, b->ylo,
                 b->lx, b->ly);
        return DEM_EINVAL;
    }
    double rmax = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double v[] = {s->x[i], s->y[i], s->vx[i], s->vy[i], s->w[i]};
        for (size_t k = 0; k < 5; k++)
            if (!isfinite(v[k])) {
                snprintf(s->errmsg, sizeof s->errmsg,
                         "particle %lld has a non-finite position or velocity",
                         (long long)s->id[i]);
                return DEM_EINVAL;
            }
        if (!(s->r[i] > 0.0) || !isfinite(s->r[i])) {
            snprintf(s->errmsg, sizeof s->errmsg, "particle %lld has radius %g",
                     (long long)s->id[i], s->r[i]);
            return DEM_EINVAL;
        }
        if (s->r[i] > rmax)
            rmax = s->r[i];
    }
    /* minimum image is unambiguous only if no pair within the cut-off can see two images */
    const double cut = 2.0 * rmax + skin;
    if (b->lx <= 2.0 * cut || b->ly <= 2.0 * cut) {
        snprintf(s->errmsg, sizeof s->errmsg,
                 "box %g x %g is too small for particles of radius %g (needs more than %g)", b->lx,
                 b->ly, rmax, 2.0 * cut);
        return DEM_EINVAL;
    }
    return DEM_OK;
}

/* Derived per-particle factors, computed exactly as LAMMPS fix nve/sphere disc computes them
 * (dtf = dt/2, dtfm = dtf / m, dtirotate = (dtf / 0.5) / (r r m)) so that both round alike.
 * Driven particles get zero factors: the integrator then leaves them where they are put. */
static void derive(struct dem_system *s)
{
    const double dtf = 0.5 * s->law.dt;
    const double dtfrotate = dtf / 0.5;
    for (size_t i = 0; i < s->n; i++) {
        s->m[i] = DEM_PI * s->r[i] * s->r[i];
        const int mobile = !s->is_driven[i];
        s->dtfm[i] = mobile ? dtf / s->m[i] : 0.0;
        s->dtir[i] = mobile ? dtfrotate / (s->r[i] * s->r[i] * s->m[i]) : 0.0;
        s->dtv[i] = mobile ? s->law.dt : 0.0;
    }
}

/* How many box lengths u lies beyond [lo, lo + l): the k for which u - k l is in it. */
static double box_lengths(double u, double lo, double l)
{
    return floor((u - lo) / l);
}

static int is_box_valid(const struct dem_box *b)
{
    return isfinite(b->xlo) && isfinite(b->ylo) && b->lx > 0.0 && b->ly > 0.0 && isfinite(b->lx) &&
           isfinite(b->ly);
}

int dem_system_check_positions(struct dem_system *s)
{
    const struct dem_box *b = &s->box;
    if (!is_box_valid(b)) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid box (%g, %g) + (%g, %g)", b->xlo, b->ylo,
                 b->lx, b->ly);
        return DEM_EINVAL;
    }
    for (size_t i = 0; i < s->n; i++) {
        if (!isfinite(s->x[i]) || !isfinite(s->y[i])) {
            snprintf(s->errmsg, sizeof s->errmsg, "particle %lld has a non-finite position",
                     (long long)s->id[i]);
            return DEM_EINVAL;
        }
        const double kx = box_lengths(s->x[i], b->xlo, b->lx);
        const double ky = box_lengths(s->y[i], b->ylo, b->ly);
        if (fabs(kx) > DEM_IMAGE_MAX || fabs(ky) > DEM_IMAGE_MAX) {
            snprintf(s->errmsg, sizeof s->errmsg,
                     "particle %lld at (%g, %g) is %g box lengths from the box: too far to be "
                     "wrapped into it (at most %d)",
                     (long long)s->id[i], s->x[i], s->y[i], fmax(fabs(kx), fabs(ky)),
                     DEM_IMAGE_MAX);
            return DEM_EINVAL;
        }
        if (fabs((double)s->ix[i] + kx) > DEM_IMAGE_MAX ||
            fabs((double)s->iy[i] + ky) > DEM_IMAGE_MAX) {
            snprintf(s->errmsg, sizeof s->errmsg,
                     "particle %lld has image counters (%d, %d) beyond +-%d once wrapped",
                     (long long)s->id[i], (int)s->ix[i], (int)s->iy[i], DEM_IMAGE_MAX);
            return DEM_EINVAL;
        }
    }
    return DEM_OK;
}

int dem_system_check_state(struct dem_system *s)
{
    const struct dem_box *b = &s->box;
    if (!is_box_valid(b)) {
        snprintf(s->errmsg, sizeof s->errmsg, "invalid box (%g, %g) + (%g, %g)", b->xlo, b->ylo,
                 b->lx, b->ly);
        return DEM_EFAIL;
    }
    for (size_t i = 0; i < s->n; i++) {
        const double v[] = {s->x[i], s->y[i], s->vx[i], s->vy[i], s->w[i]};
        for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
            if (!isfinite(v[k])) {
                snprintf(s->errmsg, sizeof s->errmsg,
                         "particle %lld is not finite: x %g, y %g, vx %g, vy %g, omega %g",
                         (long long)s->id[i], v[0], v[1], v[2], v[3], v[4]);
                return DEM_EFAIL;
            }
        if (fabs(box_lengths(s->x[i], b->xlo, b->lx)) > 1.0 ||
            fabs(box_lengths(s->y[i], b->ylo, b->ly)) > 1.0) {
            snprintf(s->errmsg, sizeof s->errmsg,
                     "particle %lld is at (%g, %g), more than a box length outside the box: it "
                     "moved further than that in one step (velocity %g, %g)",
                     (long long)s->id[i], s->x[i], s->y[i], s->vx[i], s->vy[i]);
            return DEM_EFAIL;
        }
    }
    return DEM_OK;
}

/* u wrapped into [lo, lo + l) in one step however far it is (dem_system_check_positions has
 * bounded the image counter), then at most one box length for the rounding. A coordinate
 * already in the box keeps its bits, and one a box length out gets u - l or u + l, as a step
 * of the integrator would give. */
static double wrap_one(double u, double lo, double l, int32_t *image)
{
    if (u >= lo && u < lo + l)
        return u;
    const double k = box_lengths(u, lo, l);
    int32_t im = *image + (int32_t)k;
    u -= k * l;
    if (u >= lo + l) {
        u -= l;
        im++;
    } else if (u < lo) {
        u += l;
        im--;
    }
    *image = im;
    return u;
}

void dem_system_set_dt(struct dem_system *s, double dt)
{
    s->law.dt = dt;
    derive(s);
}

static void wrap_all(struct dem_system *s)
{
    for (size_t i = 0; i < s->n; i++) {
        s->x[i] = wrap_one(s->x[i], s->box.xlo, s->box.lx, &s->ix[i]);
        s->y[i] = wrap_one(s->y[i], s->box.ylo, s->box.ly, &s->iy[i]);
    }
}

/* Two disks at one position have no contact normal (0 / 0): their forces, and then every
 * state after them, would be NaN. The list holds every pair closer than the cut-off. */
static int check_coincident(struct dem_system *s)
{
    const struct dem_neigh *nl = &s->nl;
    for (size_t i = 0; i < s->n; i++)
        DEM_NL_ROW(nl, i, k)
        {
            const size_t j = nl->j[k];
            double dx = s->x[j] - s->x[i], dy = s->y[j] - s->y[i];
            dem_box_min_image(&s->box, &dx, &dy);
            if (j != i && dx == 0.0 && dy == 0.0) {
                snprintf(s->errmsg, sizeof s->errmsg,
                         "particles %lld and %lld are at the same position (%g, %g)",
                         (long long)s->id[i], (long long)s->id[j], s->x[i], s->y[i]);
                return DEM_EINVAL;
            }
        }
    return DEM_OK;
}

int dem_system_setup(struct dem_system *s, double skin)
{
    return dem_system_setup_history(s, skin, NULL);
}

/* The list update (check, or its known outcome when moved >= 0) and the forces, timed when
 * timing.on. */
static int forces_after(struct dem_system *s, int update_history, int moved)
{
    const double t0 = s->timing.on ? dem_clock_wall_s() : 0.0;
    const int rc = moved < 0 ? dem_neigh_update(s) : dem_neigh_update_moved(s, moved);
    if (rc)
        return rc;
    const double t1 = s->timing.on ? dem_clock_wall_s() : 0.0;
    dem_contact_forces(s, update_history);
    if (s->timing.on) {
        const double t2 = dem_clock_wall_s();
        s->timing.neigh_s += t1 - t0;
        s->timing.forces_s += t2 - t1;
    }
    return DEM_OK;
}

int dem_system_forces(struct dem_system *s, int update_history)
{
    return forces_after(s, update_history, -1);
}

int dem_system_step(struct dem_system *s)
{
    dem_integrate_first(s);
    int rc = dem_system_forces(s, 1);
    if (rc)
        return rc;
    dem_integrate_second(s);
    s->step++;
    return DEM_OK;
}

/* n_steps of dem_system_step, bit for bit. Nothing looks at the state between two of them, so
 * the second half kick of one, the first half kick and drift of the next and the neighbour
 * check run as one pass over the particles (dem_integrate_second_first). */
int dem_system_run(struct dem_system *s, uint64_t n_steps)
{
    if (n_steps == 0)
        return DEM_OK;
    dem_integrate_first(s);
    int rc = forces_after(s, 1, -1);
    for (uint64_t k = 1; rc == DEM_OK && k < n_steps; k++) {
        const int moved = dem_integrate_second_first(s);
        s->step++;
        rc = forces_after(s, 1, moved);
    }
    if (rc)
        return rc;
    dem_integrate_second(s);
    s->step++;
    return DEM_OK;
}

/* Gives each listed pair its spring; a pair of the history that is not in the list cannot be
 * touching (the list holds every pair closer than r_i + r_j + skin) and is dropped. */
static int apply_history(struct dem_system *s, const struct dem_history *h)
{
    struct dem_neigh *nl = &s->nl;
    for (size_t c = 0; c < h->n; c++) {
        uint32_t i = h->pair[2 * c], j = h->pair[2 * c + 1];
        if (i >= j || j >= s->n || !isfinite(h->spring[2 * c]) || !isfinite(h->spring[2 * c + 1])) {
            snprintf(s->errmsg, sizeof s->errmsg,
                     "contact %zu: invalid pair (%u, %u) or spring for %zu particles", c, i, j,
                     s->n);
            return DEM_EINVAL;
        }
        DEM_NL_ROW(nl, i, k)
        if (nl->j[k] == j) {
            nl->is_touching[k] = 1;
            nl->sx[k] = h->spring[2 * c];
            nl->sy[k] = h->spring[2 * c + 1];
            break;
        }
    }
    return DEM_OK;
}

int dem_system_setup_history(struct dem_system *s, double skin, const struct dem_history *h)
{
    int rc = validate(s, skin);
    if (!rc)
        rc = dem_system_check_positions(s);
    if (rc)
        return rc;
    derive(s);
    wrap_all(s);
    s->nl.skin = skin;
    rc = dem_neigh_build(s);
    if (!rc)
        rc = check_coincident(s);
    if (rc)
        return rc;
    if (h) {
        rc = apply_history(s, h);
        if (rc)
            return rc;
    }
    dem_contact_forces(s, 0);
    s->is_setup = 1;
    return DEM_OK;
}

int dem_system_restore(struct dem_system *s, double skin, const struct dem_history *h)
{
    int rc = validate(s, skin);
    if (rc)
        return rc;
    derive(s);
    s->nl.skin = skin;
    rc = dem_neigh_build(s);
    if (!rc && h)
        rc = apply_history(s, h);
    if (rc)
        return rc;
    s->is_setup = 1;
    return DEM_OK;
}

static void *dup_array(const void *src, size_t bytes)
{
    void *p = malloc(bytes ? bytes : 1);
    if (p && bytes)
        memcpy(p, src, bytes);
    return p;
}

int dem_system_clone(struct dem_system *dst, const struct dem_system *src)
{
    int rc = dem_system_init(dst, src->n);
    if (rc)
        return rc;
    const size_t n = src->n, nd = n * sizeof(double);
    double *const d_dst[] = {dst->x,  dst->y, dst->vx, dst->vy,   dst->w,    dst->fx, dst->fy,
                             dst->tq, dst->r, dst->m,  dst->dtfm, dst->dtir, dst->dtv};
    const double *const d_src[] = {src->x,  src->y, src->vx, src->vy,   src->w,    src->fx, src->fy,
                                   src->tq, src->r, src->m,  src->dtfm, src->dtir, src->dtv};
    for (size_t k = 0; k < sizeof d_dst / sizeof d_dst[0]; k++)
        memcpy(d_dst[k], d_src[k], nd);
    memcpy(dst->ix, src->ix, n * sizeof *src->ix);
    memcpy(dst->iy, src->iy, n * sizeof *src->iy);
    memcpy(dst->id, src->id, n * sizeof *src->id);
    memcpy(dst->type, src->type, n * sizeof *src->type);
    memcpy(dst->is_driven, src->is_driven, n);
    dst->box = src->box;
    dst->law = src->law;
    dst->gx = src->gx;
    dst->gy = src->gy;
    dst->damping = src->damping;
    dst->step = src->step;
    memcpy(dst->virial, src->virial, sizeof src->virial);
    memcpy(dst->virial_driven, src->virial_driven, sizeof src->virial_driven);
    dst->is_setup = src->is_setup;
    dst->n_threads = src->n_threads;

    const struct dem_neigh *a = &src->nl;
    struct dem_neigh *b = &dst->nl;
    b->skin = a->skin;
    b->n_builds = a->n_builds;
    b->box0 = a->box0;
    if (!a->first)
        return DEM_OK;
    const size_t m = a->n_slots, npad = a->n_slices * DEM_NL_W;
    b->first = dup_array(a->first, n * sizeof *a->first);
    b->last = dup_array(a->last, n * sizeof *a->last);
    b->len = dup_array(a->len, (npad ? npad : 1) * sizeof *a->len);
    b->slice_first = dup_array(a->slice_first, (a->n_slices + 1) * sizeof *a->slice_first);
    b->col_first = dup_array(a->col_first, (n + 1) * sizeof *a->col_first);
    b->col_k = dup_array(a->col_k, a->n_pairs * sizeof *a->col_k);
    b->x0 = dup_array(a->x0, nd);
    b->y0 = dup_array(a->y0, nd);
    b->cell_next = malloc(n * sizeof *b->cell_next);
    b->scratch = malloc(n * sizeof *b->scratch);
    /* the arrays the kernels load whole vectors from are 64-byte aligned */
    const size_t mb = (m ? m : 1) * sizeof(double);
    b->j = dem_neigh_alloc64((m ? m : 1) * sizeof *b->j);
    b->is_touching = dem_neigh_alloc64(m ? m : 1);
    b->sx = dem_neigh_alloc64(mb);
    b->sy = dem_neigh_alloc64(mb);
    b->pf1 = dem_neigh_alloc64(mb);
    b->pf2 = dem_neigh_alloc64(mb);
    b->ptj = dem_neigh_alloc64(mb);
    b->rec = dem_neigh_alloc64(8 * sizeof(double) * (n + DEM_NL_W));
    b->vblk = malloc(64 * sizeof(double) * (n / DEM_NL_VBLOCK_DISKS + 1));
    b->n_pairs = a->n_pairs;
    b->n_slots = b->cap_slots = m;
    b->n_slices = a->n_slices;
    b->cap_scratch = n;
    if (!b->first || !b->last || !b->len || !b->slice_first || !b->col_first || !b->col_k ||
        !b->j || !b->is_touching || !b->sx || !b->sy || !b->pf1 || !b->pf2 || !b->ptj || !b->rec ||
        !b->vblk || !b->x0 || !b->y0 || !b->cell_next || !b->scratch) {
        dem_system_release(dst);
        return DEM_ENOMEM;
    }
    memcpy(b->j, a->j, m * sizeof *a->j);
    memcpy(b->is_touching, a->is_touching, m);
    memcpy(b->sx, a->sx, m * sizeof *a->sx);
    memcpy(b->sy, a->sy, m * sizeof *a->sy);
    memcpy(b->pf1, a->pf1, m * sizeof *a->pf1);
    memcpy(b->pf2, a->pf2, m * sizeof *a->pf2);
    memcpy(b->ptj, a->ptj, m * sizeof *a->ptj);
    return DEM_OK;
}

void dem_system_scale(struct dem_system *s, double factor)
{
    struct dem_box *b = &s->box;
    for (size_t i = 0; i < s->n; i++) {
        s->x[i] = b->xlo + (s->x[i] - b->xlo) * factor;
        s->y[i] = b->ylo + (s->y[i] - b->ylo) * factor;
    }
    b->lx *= factor;
    b->ly *= factor;
    /* rounding may put a disk a hair outside the new box */
    wrap_all(s);
}

uint32_t dem_system_morton(uint32_t a, uint32_t b)
{
    uint32_t m = 0;
    for (int k = 0; k < 16; k++)
        m |= ((a >> k) & 1u) << (2 * k) | ((b >> k) & 1u) << (2 * k + 1);
    return m;
}

static uint32_t band_index(double u)
{
    const double f = floor(u);
    return f < 0.0 ? 0u : (f > 65535.0 ? 65535u : (uint32_t)f);
}

uint32_t dem_system_order_key(double x, double y, double xlo, double ylo, double band)
{
    return band_index((y - ylo) / band) << 16 | band_index((x - xlo) / band);
}

struct sort_key {
    uint32_t key, index;
};

static int cmp_sort_key(const void *a, const void *b)
{
    const struct sort_key *x = a, *y = b;
    if (x->key != y->key)
        return (x->key > y->key) - (x->key < y->key);
    return (x->index > y->index) - (x->index < y->index);
}

/* Applies the permutation new[k] = old[perm[k]] to one array of elements of size bytes. */
static void permute(void *array, size_t size, const struct sort_key *perm, size_t n, void *tmp)
{
    unsigned char *a = array, *t = tmp;
    for (size_t k = 0; k < n; k++)
        memcpy(t + k * size, a + (size_t)perm[k].index * size, size);
    memcpy(a, t, n * size);
}

/* The reordering itself; with inv, also inv[old index] = new index. */
static int sort_order(struct dem_system *s, uint32_t *inv)
{
    const size_t n = s->n;
    struct sort_key *perm = malloc(n * sizeof *perm);
    void *tmp = malloc(n * sizeof(double));
    if (!perm || !tmp) {
        free(perm);
        free(tmp);
        return DEM_ENOMEM;
    }
    for (size_t i = 0; i < n; i++)
        perm[i] = (struct sort_key){
            dem_system_order_key(s->x[i], s->y[i], s->box.xlo, s->box.ylo, DEM_ORDER_BAND),
            (uint32_t)i};
    qsort(perm, n, sizeof *perm, cmp_sort_key);
    double *d[] = {s->x, s->y, s->vx, s->vy, s->w, s->r, s->fx, s->fy, s->tq};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++)
        permute(d[k], sizeof(double), perm, n, tmp);
    permute(s->id, sizeof *s->id, perm, n, tmp);
    permute(s->type, sizeof *s->type, perm, n, tmp);
    permute(s->ix, sizeof *s->ix, perm, n, tmp);
    permute(s->iy, sizeof *s->iy, perm, n, tmp);
    permute(s->is_driven, 1, perm, n, tmp);
    if (inv)
        for (size_t k = 0; k < n; k++)
            inv[perm[k].index] = (uint32_t)k;
    free(perm);
    free(tmp);
    return DEM_OK;
}

int dem_system_sort_spatial(struct dem_system *s)
{
    if (s->is_setup) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot reorder a system that is set up");
        return DEM_EINVAL;
    }
    return sort_order(s, NULL);
}

int dem_system_threads(const struct dem_system *s)
{
    return dem_threads(s);
}

int dem_system_reorder(struct dem_system *s)
{
    if (!s->is_setup)
        return sort_order(s, NULL);
    struct dem_history h;
    int rc = dem_history_collect(s, &h);
    if (rc)
        return rc;
    uint32_t *inv = malloc(s->n * sizeof *inv);
    if (!inv) {
        dem_history_release(&h);
        return DEM_ENOMEM;
    }
    const double skin = s->nl.skin;
    s->is_setup = 0;
    dem_neigh_release(&s->nl);
    rc = sort_order(s, inv);
    /* each spring to its pair's new indices, kept as (lower, higher): seen from the other disk
     * a spring is the exact negative (every term of its update changes sign) */
    for (size_t c = 0; !rc && c < h.n; c++) {
        uint32_t a = inv[h.pair[2 * c]], b = inv[h.pair[2 * c + 1]];
        if (a > b) {
            const uint32_t t = a;
            a = b;
            b = t;
            h.spring[2 * c] = -h.spring[2 * c];
            h.spring[2 * c + 1] = -h.spring[2 * c + 1];
        }
        h.pair[2 * c] = a;
        h.pair[2 * c + 1] = b;
    }
    /* the forces of the last evaluation came along with their disks (they were made from the
     * half-step velocities and cannot be recomputed): restored, not set up */
    if (!rc)
        rc = dem_system_restore(s, skin, &h);
    free(inv);
    dem_history_release(&h);
    return rc;
}
