/* neigh.c - the Verlet neighbour list: a cell list finds every pair closer than
 * r_i + r_j + skin, stored as a half list (j > i, ascending j per row) in slices of eight rows
 * (dem.h, struct dem_neigh), with each disk's column (the rows it appears in); a displacement
 * check decides when to rebuild; every rebuild carries the tangential history of each
 * touching pair over to the new list.
 *
 * Invariant that makes forces independent of the list (VERIFICATION C15): between two builds
 * no pair can come into contact unless it is in the list (a rebuild happens before any disk
 * has moved skin / 2), and rows and columns are in ascending index, so the order in which
 * contact.c adds up the forces on a disk depends only on which pairs touch, never on the skin,
 * the padding or on when the list was built.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core_internal.h"
#include "par.h"

/* The arrays a build makes (the list, its history and columns), not the scratch. */
static void free_list(struct dem_neigh *nl)
{
    free(nl->first);
    free(nl->last);
    free(nl->len);
    free(nl->slice_first);
    free(nl->j);
    free(nl->is_touching);
    free(nl->sx);
    free(nl->sy);
    free(nl->col_first);
    free(nl->col_k);
    free(nl->pf1);
    free(nl->pf2);
    free(nl->ptj);
}

void dem_neigh_release(struct dem_neigh *nl)
{
    free_list(nl);
    free(nl->rec);
    free(nl->vblk);
    free(nl->x0);
    free(nl->y0);
    free(nl->cell_head);
    free(nl->cell_next);
    free(nl->scratch);
    double skin = nl->skin;
    memset(nl, 0, sizeof *nl);
    nl->skin = skin;
}

/* The rows of a new list in plain CSR form while it is collected. */
struct rows {
    size_t n, cap;
    size_t *first;
    uint32_t *j;
};

static int rows_reserve(struct rows *p, size_t cap)
{
    if (cap <= p->cap)
        return DEM_OK;
    size_t c = p->cap ? p->cap : 1024;
    while (c < cap)
        c *= 2;
    uint32_t *j = realloc(p->j, c * sizeof *j);
    if (!j)
        return DEM_ENOMEM;
    p->j = j;
    p->cap = c;
    return DEM_OK;
}

static int grow_u32(uint32_t **a, size_t *cap, size_t want)
{
    if (want <= *cap)
        return DEM_OK;
    size_t c = *cap ? *cap : 64;
    while (c < want)
        c *= 2;
    uint32_t *p = realloc(*a, c * sizeof *p);
    if (!p)
        return DEM_ENOMEM;
    *a = p;
    *cap = c;
    return DEM_OK;
}

static int is_candidate(const struct dem_system *s, uint32_t i, uint32_t j, double skin)
{
    if (s->is_driven[i] && s->is_driven[j])
        return 0;
    double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j];
    dem_box_min_image(&s->box, &dx, &dy);
    const double cut = s->r[i] + s->r[j] + skin;
    return dx * dx + dy * dy < cut * cut;
}

static void sort_u32(uint32_t *a, size_t n)
{
    for (size_t k = 1; k < n; k++) {
        uint32_t v = a[k];
        size_t m = k;
        while (m > 0 && a[m - 1] > v) {
            a[m] = a[m - 1];
            m--;
        }
        a[m] = v;
    }
}

/* The cells of side >= cut along a box side of length len: at most 2^26 (then the sparse-box
 * rule below shrinks the grid), never a double past size_t (a box of 1e300). */
static size_t cells_along(double len, double cut)
{
    const double c = floor(len / cut);
    return c >= 67108864.0 ? 67108864 : c >= 0.0 ? (size_t)c : 0;
}

/* The cell of coordinate u along a side [lo, lo + l) of c cells. A disk the integrator has
 * left outside the box (more than a box length in one step: dem_system_check_state says so
 * afterwards), or a NaN, goes to an end cell instead of converting a double past size_t. */
static size_t cell_along(double u, double lo, double l, size_t c)
{
    const double f = (u - lo) / l * (double)c;
    return f >= 0.0 && f < (double)c ? (size_t)f : f >= (double)c ? c - 1 : 0;
}

/* Bins every particle into cells of side >= the largest cut-off. Returns the number of cells
 * per side in *ncx, *ncy, or 0 when the box holds fewer than three per side (then the build
 * looks at all pairs: only tiny test systems do that). */
static int bin(struct dem_system *s, double cutmax, size_t *ncx, size_t *ncy)
{
    struct dem_neigh *nl = &s->nl;
    size_t cx = cells_along(s->box.lx, cutmax), cy = cells_along(s->box.ly, cutmax);
    if (cx < 3 || cy < 3) {
        *ncx = *ncy = 0;
        return DEM_OK;
    }
    if (cx * cy > 4 * s->n + 64) { /* do not let a huge sparse box allocate a huge grid */
        double f = sqrt((double)(cx * cy) / (double)(4 * s->n + 64));
        cx = (size_t)((double)cx / f);
        cy = (size_t)((double)cy / f);
        if (cx < 3 || cy < 3) {
            *ncx = *ncy = 0;
            return DEM_OK;
        }
    }
    if (cx * cy > nl->cap_cells) {
        uint32_t *h = realloc(nl->cell_head, cx * cy * sizeof *h);
        if (!h)
            return DEM_ENOMEM;
        nl->cell_head = h;
        nl->cap_cells = cx * cy;
    }
    nl->n_cells = cx * cy;
    for (size_t c = 0; c < cx * cy; c++)
        nl->cell_head[c] = UINT32_MAX;
    /* insert in descending index so each cell's chain comes out ascending */
    for (size_t k = s->n; k-- > 0;) {
        const size_t a = cell_along(s->x[k], s->box.xlo, s->box.lx, cx);
        const size_t b = cell_along(s->y[k], s->box.ylo, s->box.ly, cy);
        nl->cell_next[k] = nl->cell_head[b * cx + a];
        nl->cell_head[b * cx + a] = (uint32_t)k;
    }
    *ncx = cx;
    *ncy = cy;
    return DEM_OK;
}

static size_t cell_of(const struct dem_system *s, size_t k, size_t cx, size_t cy)
{
    return cell_along(s->y[k], s->box.ylo, s->box.ly, cy) * cx +
           cell_along(s->x[k], s->box.xlo, s->box.lx, cx);
}

/* Collects the partners j > i of row i into nl->scratch, ascending; returns their number. */
static size_t collect_row(struct dem_system *s, uint32_t i, size_t cx, size_t cy)
{
    struct dem_neigh *nl = &s->nl;
    size_t count = 0;
    if (cx == 0) {
        for (uint32_t j = i + 1; j < s->n; j++)
            if (is_candidate(s, i, j, nl->skin))
                nl->scratch[count++] = j;
        return count;
    }
    const size_t c = cell_of(s, i, cx, cy);
    const size_t a = c % cx, b = c / cx;
    for (size_t db = 0; db < 3; db++) {
        const size_t bb = (b + cy - 1 + db) % cy;
        for (size_t da = 0; da < 3; da++) {
            const size_t aa = (a + cx - 1 + da) % cx;
            for (uint32_t j = nl->cell_head[bb * cx + aa]; j != UINT32_MAX; j = nl->cell_next[j])
                if (j > i && is_candidate(s, i, j, nl->skin))
                    nl->scratch[count++] = j;
        }
    }
    sort_u32(nl->scratch, count);
    return count;
}

/* Copies the history of every touching pair of the old list into the new one. Both lists hold
 * their rows in ascending j, so one merge per row finds each pair. A touching pair is always in
 * the new list: it is closer than r_i + r_j. */
static void carry_history(const struct dem_neigh *old, struct dem_neigh *nl, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        size_t a = old->first[i], a_end = old->last[i];
        size_t b = nl->first[i], b_end = nl->last[i];
        while (a < a_end && b < b_end) {
            if (old->j[a] < nl->j[b]) {
                a += DEM_NL_W;
            } else if (old->j[a] > nl->j[b]) {
                b += DEM_NL_W;
            } else {
                nl->is_touching[b] = old->is_touching[a];
                nl->sx[b] = old->sx[a];
                nl->sy[b] = old->sy[a];
                a += DEM_NL_W;
                b += DEM_NL_W;
            }
        }
    }
}

/* Moves the list arrays and counts of a freshly laid out list into nl (whose own are freed). */
static void take_list(struct dem_neigh *nl, const struct dem_neigh *t)
{
    nl->first = t->first;
    nl->last = t->last;
    nl->len = t->len;
    nl->slice_first = t->slice_first;
    nl->j = t->j;
    nl->is_touching = t->is_touching;
    nl->sx = t->sx;
    nl->sy = t->sy;
    nl->col_first = t->col_first;
    nl->col_k = t->col_k;
    nl->pf1 = t->pf1;
    nl->pf2 = t->pf2;
    nl->ptj = t->ptj;
    nl->n_pairs = t->n_pairs;
    nl->n_slots = nl->cap_slots = t->n_slots;
    nl->n_slices = t->n_slices;
}

void *dem_neigh_alloc64(size_t bytes)
{
    size_t r = (bytes + 63) / 64 * 64;
    return aligned_alloc(64, r ? r : 64);
}

/* Lays the collected rows out in slices (struct dem_neigh), with zeroed history, and builds
 * the columns, into *nl, which holds nothing yet. */
static int layout(struct dem_neigh *nl, const struct rows *p, size_t n)
{
    const size_t nsl = (n + DEM_NL_W - 1) / DEM_NL_W, npad = nsl * DEM_NL_W;
    struct dem_neigh t = {0};
    t.first = malloc((n + 1) * sizeof *t.first);
    t.last = malloc((n + 1) * sizeof *t.last);
    t.len = calloc(npad ? npad : 1, sizeof *t.len);
    t.slice_first = malloc((nsl + 1) * sizeof *t.slice_first);
    t.col_first = calloc(n + 1, sizeof *t.col_first);
    t.col_k = malloc((p->n ? p->n : 1) * sizeof *t.col_k);
    int rc = DEM_ENOMEM;
    if (!t.first || !t.last || !t.len || !t.slice_first || !t.col_first || !t.col_k)
        goto fail;
    size_t off = 0;
    for (size_t b = 0; b < nsl; b++) {
        uint32_t longest = 0;
        for (size_t i = b * DEM_NL_W; i < n && i < (b + 1) * DEM_NL_W; i++) {
            t.len[i] = (uint32_t)(p->first[i + 1] - p->first[i]);
            longest = t.len[i] > longest ? t.len[i] : longest;
        }
        t.slice_first[b] = off;
        off += longest;
    }
    t.slice_first[nsl] = off;
    t.n_slots = off * DEM_NL_W;
    t.n_slices = nsl;
    t.n_pairs = p->n;
    const size_t m = t.n_slots ? t.n_slots : 1;
    t.j = dem_neigh_alloc64(m * sizeof *t.j);
    t.is_touching = dem_neigh_alloc64(m);
    t.sx = dem_neigh_alloc64(m * sizeof *t.sx);
    t.sy = dem_neigh_alloc64(m * sizeof *t.sy);
    t.pf1 = dem_neigh_alloc64(m * sizeof *t.pf1);
    t.pf2 = dem_neigh_alloc64(m * sizeof *t.pf2);
    t.ptj = dem_neigh_alloc64(m * sizeof *t.ptj);
    if (!t.j || !t.is_touching || !t.sx || !t.sy || !t.pf1 || !t.pf2 || !t.ptj)
        goto fail;
    memset(t.is_touching, 0, t.n_slots);
    memset(t.sx, 0, t.n_slots * sizeof *t.sx);
    memset(t.sy, 0, t.n_slots * sizeof *t.sy);
    memset(t.pf1, 0, t.n_slots * sizeof *t.pf1);
    memset(t.pf2, 0, t.n_slots * sizeof *t.pf2);
    memset(t.ptj, 0, t.n_slots * sizeof *t.ptj);
    for (size_t b = 0; b < nsl; b++) {
        const size_t rows = t.slice_first[b + 1] - t.slice_first[b];
        for (size_t l = 0; l < DEM_NL_W; l++) {
            const size_t i = b * DEM_NL_W + l;
            for (size_t q = 0; q < rows; q++) {
                const size_t k = (t.slice_first[b] + q) * DEM_NL_W + l;
                t.j[k] = i < n && q < t.len[i] ? p->j[p->first[i] + q] : (uint32_t)(i < n ? i : 0);
            }
            if (i < n) {
                t.first[i] = t.slice_first[b] * DEM_NL_W + l;
                t.last[i] = t.first[i] + (size_t)t.len[i] * DEM_NL_W;
            }
        }
    }
    /* columns: count, offsets, then fill in ascending row */
    for (size_t q = 0; q < p->n; q++)
        t.col_first[p->j[q] + 1]++;
    for (size_t i = 0; i < n; i++)
        t.col_first[i + 1] += t.col_first[i];
    size_t *fill = malloc((n + 1) * sizeof *fill);
    if (!fill)
        goto fail;
    memcpy(fill, t.col_first, (n + 1) * sizeof *fill);
    for (size_t i = 0; i < n; i++)
        DEM_NL_ROW(&t, i, k)
    t.col_k[fill[t.j[k]]++] = (uint32_t)k;
    free(fill);

    t.cap_slots = t.n_slots;
    *nl = t;
    return DEM_OK;
fail:
    dem_neigh_release(&t);
    return rc;
}

/* Per-particle scratch, allocated once: the cell chains, the reference positions and a row
 * buffer as long as the system (a row can never have more partners than that). */
static int ensure_scratch(struct dem_system *s)
{
    struct dem_neigh *nl = &s->nl;
    if (!nl->cell_next) {
        nl->cell_next = malloc(s->n * sizeof *nl->cell_next);
        nl->x0 = malloc(s->n * sizeof *nl->x0);
        nl->y0 = malloc(s->n * sizeof *nl->y0);
        nl->rec = dem_neigh_alloc64(8 * sizeof(double) * (s->n + DEM_NL_W));
        nl->vblk = malloc(64 * sizeof(double) * (s->n / DEM_NL_VBLOCK_DISKS + 1));
        if (!nl->cell_next || !nl->x0 || !nl->y0 || !nl->rec || !nl->vblk)
            return DEM_ENOMEM;
    }
    return grow_u32(&nl->scratch, &nl->cap_scratch, s->n);
}

int dem_neigh_build(struct dem_system *s)
{
    struct dem_neigh *nl = &s->nl;
    int rc = ensure_scratch(s);
    if (rc)
        return rc;
    double rmax = 0.0;
    for (size_t k = 0; k < s->n; k++)
        rmax = s->r[k] > rmax ? s->r[k] : rmax;
    size_t cx, cy;
    rc = bin(s, 2.0 * rmax + nl->skin, &cx, &cy);
    if (rc)
        return rc;

    struct rows p = {0};
    p.first = malloc((s->n + 1) * sizeof *p.first);
    rc = p.first ? rows_reserve(&p, nl->n_pairs + nl->n_pairs / 8 + 16) : DEM_ENOMEM;
    for (uint32_t i = 0; rc == DEM_OK && i < s->n; i++) {
        size_t count = collect_row(s, i, cx, cy);
        p.first[i] = p.n;
        rc = rows_reserve(&p, p.n + count);
        if (rc)
            break;
        memcpy(p.j + p.n, nl->scratch, count * sizeof *p.j);
        p.n += count;
    }
    if (rc == DEM_OK) {
        p.first[s->n] = p.n;
        /* the new list is laid out beside the old one, whose springs it then takes */
        struct dem_neigh fresh = {0};
        rc = layout(&fresh, &p, s->n);
        if (rc == DEM_OK) {
            if (nl->first)
                carry_history(nl, &fresh, s->n);
            free_list(nl);
            take_list(nl, &fresh);
        }
    }
    free(p.first);
    free(p.j);
    if (rc)
        return rc;
    memcpy(nl->x0, s->x, s->n * sizeof *s->x);
    memcpy(nl->y0, s->y, s->n * sizeof *s->y);
    nl->box0 = s->box;
    nl->n_builds++;
    return DEM_OK;
}

/* 1 if some particle moved more than sqrt(limit) since the last build, in one branch-free
 * (vectorisable) pass. */
DEM_HOT_LOOP static int moved_beyond_range(const struct dem_system *s, double limit, size_t lo,
                                           size_t hi)
{
    const struct dem_neigh *nl = &s->nl;
    const double *restrict x = s->x, *restrict y = s->y, *restrict x0 = nl->x0,
                           *restrict y0 = nl->y0;
    const double lx = s->box.lx, ly = s->box.ly;
    long beyond = 0;
    DEM_IVDEP for (size_t k = lo; k < hi; k++)
    {
        double dx = x[k] - x0[k], dy = y[k] - y0[k];
        dx = dx > 0.5 * lx ? dx - lx : (dx < -0.5 * lx ? dx + lx : dx);
        dy = dy > 0.5 * ly ? dy - ly : (dy < -0.5 * ly ? dy + ly : dy);
        beyond |= dx * dx + dy * dy > limit;
    }
    return beyond != 0;
}

static int moved_beyond(const struct dem_system *s, double limit)
{
    const int nt = dem_threads(s);
    if (nt == 1)
        return moved_beyond_range(s, limit, 0, s->n);
    int beyond = 0;
    _Pragma("omp parallel num_threads(nt) reduction(| : beyond)")
    {
        size_t lo, hi;
        dem_par_range(s->n, DEM_NL_W, &lo, &hi);
        beyond |= moved_beyond_range(s, limit, lo, hi);
    }
    return beyond;
}

static int box_changed(const struct dem_system *s)
{
    const struct dem_neigh *nl = &s->nl;
    return nl->box0.xlo != s->box.xlo || nl->box0.ylo != s->box.ylo || nl->box0.lx != s->box.lx ||
           nl->box0.ly != s->box.ly;
}

int dem_neigh_update(struct dem_system *s)
{
    if (box_changed(s))
        return dem_neigh_build(s);
    const double limit = 0.25 * s->nl.skin * s->nl.skin; /* (skin / 2)^2 */
    return moved_beyond(s, limit) ? dem_neigh_build(s) : DEM_OK;
}

int dem_neigh_update_moved(struct dem_system *s, int moved)
{
    return moved || box_changed(s) ? dem_neigh_build(s) : DEM_OK;
}
