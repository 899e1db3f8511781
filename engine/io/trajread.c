/* trajread.c - reading the trajectories traj.c writes (schema/trajectory.md), one frame at a
 * time: the analysis streams through 1e4 frames of 5000 disks and never holds more than one
 * segment's scalars and the frame it was asked for. A reader checks what it relies on (the
 * format tag, contiguous segments, the same disks in every file) and ignores `.tmp` files,
 * which are unfinished writes of a running job. It does not write anything.
 */
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem_h5.h"
#include "dem_io.h"

struct dem_trajread_seg {
    char name[64];
    uint64_t first, n_frames;
};

static int fail(struct dem_trajread *r, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int fail(struct dem_trajread *r, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->errmsg, sizeof r->errmsg, fmt, ap);
    va_end(ap);
    return code;
}

/* A final segment name PREFIX-DIGITS.h5 (never NAME.h5.tmp). */
static int is_segment_name(const char *name, const char *prefix)
{
    const size_t lp = strlen(prefix), ln = strlen(name);
    if (ln < lp + 5 || strncmp(name, prefix, lp) || name[lp] != '-' || strcmp(name + ln - 3, ".h5"))
        return 0;
    for (size_t k = lp + 1; k < ln - 3; k++)
        if (name[k] < '0' || name[k] > '9')
            return 0;
    return ln - 3 > lp + 1;
}

static int cmp_seg(const void *a, const void *b)
{
    const struct dem_trajread_seg *x = a, *y = b;
    const size_t lx = strlen(x->name), ly = strlen(y->name);
    return lx != ly ? (lx < ly ? -1 : 1) : strcmp(x->name, y->name);
}

static void seg_path(const struct dem_trajread *r, size_t k, char *path, size_t size)
{
    if (r->dir[0])
        snprintf(path, size, "%s/%s", r->dir, r->segs[k].name);
    else
        snprintf(path, size, "%s", r->segs[k].name);
}

static void close_current(struct dem_trajread *r)
{
    if (r->h5) {
        dem_h5_close(r->h5);
        free(r->h5);
        r->h5 = NULL;
    }
    r->cur = SIZE_MAX;
}

void dem_trajread_close(struct dem_trajread *r)
{
    close_current(r);
    free(r->radius);
    free(r->boundary);
    free(r->segs);
    free(r->frames);
    r->radius = NULL;
    r->boundary = NULL;
    r->segs = NULL;
    r->frames = NULL;
    r->n_segs = 0;
}

/* The radii and boundary flags of an open segment are those of the first one. */
static int same_disks(struct dem_trajread *r, struct dem_h5 *h)
{
    const size_t n = r->n;
    double *rad = malloc((n + 1) * sizeof *rad);
    uint8_t *bnd = malloc(n + 1);
    int rc = rad && bnd ? DEM_OK : fail(r, DEM_ENOMEM, "out of memory");
    if (!rc)
        rc = dem_h5_read(h, "/particles/all/radius", H5T_NATIVE_DOUBLE, n, 0, rad);
    if (!rc)
        rc = dem_h5_read(h, "/particles/all/boundary", H5T_NATIVE_UINT8, n, 0, bnd);
    if (!rc && (memcmp(rad, r->radius, n * sizeof *rad) || memcmp(bnd, r->boundary, n)))
        rc = fail(r, DEM_EFORMAT, "'%.300s': not the same disks as '%.300s'", r->path,
                  r->segs[0].name);
    free(rad);
    free(bnd);
    return rc;
}

/* Opens segment k, checks its format and shape against the first; keeps it open in r->h5. */
static int open_segment(struct dem_trajread *r, size_t k, int is_first)
{
    close_current(r);
    struct dem_h5 *h = malloc(sizeof *h);
    if (!h)
        return fail(r, DEM_ENOMEM, "out of memory");
    seg_path(r, k, r->path, sizeof r->path);
    int rc = dem_h5_open(h, r->path, r->errmsg, sizeof r->errmsg);
    if (rc) {
        free(h);
        return rc;
    }
    r->h5 = h;
    r->cur = k;
    char fmt[64] = "";
    uint64_t first = 0, nf = 0;
    size_t n = 0;
    rc = dem_h5_get_string(h, "/demq", "format", fmt, sizeof fmt);
    if (!rc && strcmp(fmt, "demq-trajectory"))
        return fail(r, DEM_EFORMAT, "'%.300s': not a demq trajectory (format '%.300s')", r->path,
                    fmt);
    if (!rc)
        rc = dem_h5_get_u64(h, "/demq", "first_frame", &first);
    if (!rc)
        rc = dem_h5_get_u64(h, "/demq", "n_frames", &nf);
    if (!rc)
        rc = dem_h5_rows(h, "/particles/all/radius", &n);
    if (rc)
        return rc;
    if (nf == 0)
        return fail(r, DEM_EFORMAT, "'%.300s': no frames", r->path);
    if (is_first) {
        r->n = n;
        r->radius = malloc((n + 1) * sizeof *r->radius);
        r->boundary = malloc(n + 1);
        if (!r->radius || !r->boundary)
            return fail(r, DEM_ENOMEM, "out of memory");
        rc = dem_h5_read(h, "/particles/all/radius", H5T_NATIVE_DOUBLE, n, 0, r->radius);
        if (!rc)
            rc = dem_h5_read(h, "/particles/all/boundary", H5T_NATIVE_UINT8, n, 0, r->boundary);
        for (size_t q = 0; !rc && q < DEM_TRAJ_N_PARAMS; q++)
            if (!dem_h5_has_attr(h, "/parameters", dem_traj_param_names[q]) ||
                dem_h5_get_double(h, "/parameters", dem_traj_param_names[q], &r->param[q]))
                r->param[q] = NAN;
        if (rc)
            return rc;
    } else if (n != r->n) {
        return fail(r, DEM_EFORMAT, "'%.300s': a different number of disks than '%.300s'", r->path,
                    r->segs[0].name);
    } else {
        rc = same_disks(r, h);
        if (rc)
            return rc;
    }
    if (r->segs[k].n_frames && (first != r->segs[k].first || nf != r->segs[k].n_frames))
        return fail(r, DEM_EFORMAT, "'%.300s' changed while it was read", r->path);
    r->segs[k].first = first;
    r->segs[k].n_frames = nf;
    return DEM_OK;
}

/* 1 if the dataset /a/b/value exists (each link of the path checked in turn). */
static int has_dataset(struct dem_h5 *h, const char *path)
{
    char part[256];
    for (const char *c = path + 1;; c++) {
        if (*c != '/' && *c != '\0')
            continue;
        const size_t len = (size_t)(c - path);
        if (len >= sizeof part)
            return 0;
        memcpy(part, path, len);
        part[len] = '\0';
        if (H5Lexists(h->file, part, h->lapl) <= 0)
            return 0;
        if (*c == '\0')
            return 1;
    }
}

/* The scalars of every frame of the open segment, into r->frames. */
static int read_scalars(struct dem_trajread *r)
{
    struct dem_h5 *h = r->h5;
    const size_t nf = (size_t)r->segs[r->cur].n_frames;
    if (nf > r->cap_frames) {
        struct dem_frame *f = realloc(r->frames, nf * sizeof *f);
        if (!f)
            return fail(r, DEM_ENOMEM, "out of memory");
        r->frames = f;
        r->cap_frames = nf;
    }
    static const struct {
        const char *name;
        size_t offset;
        int is_optional; /* since 0.3.0: NaN in older trajectories */
    } cols[] = {
        {"/observables/gamma/value", offsetof(struct dem_frame, gamma), 0},
        {"/observables/H/value", offsetof(struct dem_frame, H), 0},
        {"/observables/phi/value", offsetof(struct dem_frame, phi), 0},
        {"/observables/pressure/value", offsetof(struct dem_frame, pressure), 0},
        {"/observables/pressure_cycle_mean/value", offsetof(struct dem_frame, pressure_mean), 0},
        {"/observables/sigma_xy/value", offsetof(struct dem_frame, sigma_xy), 0},
        {"/observables/z/value", offsetof(struct dem_frame, z), 0},
        {"/observables/rattler_fraction/value", offsetof(struct dem_frame, rattler_fraction), 0},
        {"/observables/dx2/value", offsetof(struct dem_frame, dx2), 0},
        {"/particles/all/position/time", offsetof(struct dem_frame, time), 0},
        {"/observables/pressure_cycle_min/value", offsetof(struct dem_frame, pressure_min), 1},
        {"/observables/pressure_cycle_p05/value", offsetof(struct dem_frame, pressure_p05), 1},
        {"/observables/pressure_cycle_p95/value", offsetof(struct dem_frame, pressure_p95), 1},
        {"/observables/pressure_cycle_max/value", offsetof(struct dem_frame, pressure_max), 1},
    };
    double *col = malloc((nf + 1) * 4 * sizeof *col);
    int64_t *icol = malloc((nf + 1) * sizeof *icol);
    int rc = col && icol ? DEM_OK : fail(r, DEM_ENOMEM, "out of memory");
    for (size_t q = 0; !rc && q < sizeof cols / sizeof cols[0]; q++) {
        if (cols[q].is_optional && !has_dataset(h, cols[q].name)) {
            for (size_t k = 0; k < nf; k++)
                col[k] = NAN;
        } else {
            rc = dem_h5_read(h, cols[q].name, H5T_NATIVE_DOUBLE, nf, 0, col);
        }
        for (size_t k = 0; !rc && k < nf; k++)
            memcpy((char *)&r->frames[k] + cols[q].offset, &col[k], sizeof(double));
    }
    if (!rc)
        rc = dem_h5_read(h, "/observables/cycle/value", H5T_NATIVE_INT64, nf, 0, icol);
    for (size_t k = 0; !rc && k < nf; k++)
        r->frames[k].cycle = (uint64_t)icol[k];
    if (!rc)
        rc = dem_h5_read(h, "/particles/all/position/step", H5T_NATIVE_INT64, nf, 0, icol);
    for (size_t k = 0; !rc && k < nf; k++)
        r->frames[k].step = (uint64_t)icol[k];
    if (!rc)
        rc =
            dem_h5_read_rows(h, "/particles/all/box/edges/value", H5T_NATIVE_DOUBLE, 0, nf, 4, col);
    for (size_t k = 0; !rc && k < nf; k++)
        r->frames[k].L = col[4 * k];
    free(col);
    free(icol);
    return rc;
}

/* The files of the series: every segment PREFIX-DIGITS.h5 of dir, in name order. */
static int list_segments(struct dem_trajread *r, const char *dir, const char *prefix)
{
    DIR *d = opendir(dir);
    if (!d) {
        r->is_missing = errno == ENOENT;
        return fail(r, r->is_missing ? DEM_EINVAL : DEM_EIO, "cannot open '%.300s': %s", dir,
                    strerror(errno));
    }
    size_t cap = 0;
    struct dirent *e;
    int rc = DEM_OK;
    while (!rc && (e = readdir(d))) {
        if (!is_segment_name(e->d_name, prefix) || strlen(e->d_name) >= sizeof r->segs->name)
            continue;
        if (r->n_segs == cap) {
            cap = cap ? 2 * cap : 64;
            struct dem_trajread_seg *s = realloc(r->segs, cap * sizeof *s);
            if (!s) {
                rc = fail(r, DEM_ENOMEM, "out of memory");
                break;
            }
            r->segs = s;
        }
        struct dem_trajread_seg *s = &r->segs[r->n_segs++];
        memset(s, 0, sizeof *s);
        snprintf(s->name, sizeof s->name, "%s", e->d_name);
    }
    closedir(d);
    if (!rc && r->n_segs == 0) {
        r->is_missing = 1;
        return fail(r, DEM_EINVAL, "no '%s-*.h5' trajectory file in '%.300s'", prefix, dir);
    }
    if (!rc)
        qsort(r->segs, r->n_segs, sizeof *r->segs, cmp_seg);
    return rc;
}

/* Opens every segment once: format, disks, contiguity. */
static int check_series(struct dem_trajread *r)
{
    for (size_t k = 0; k < r->n_segs; k++) {
        int rc = open_segment(r, k, k == 0);
        if (rc)
            return rc;
        if (r->segs[k].first != r->n_frames) {
            char want[64];
            snprintf(want, sizeof want, "%llu", (unsigned long long)r->n_frames);
            return fail(r, DEM_EFORMAT,
                        "'%.300s' does not start at frame %s (a segment is missing)", r->path,
                        want);
        }
        r->n_frames += r->segs[k].n_frames;
    }
    close_current(r);
    return DEM_OK;
}

static int open_common(struct dem_trajread *r)
{
    int rc = check_series(r);
    if (rc)
        dem_trajread_close(r);
    return rc;
}

int dem_trajread_open(struct dem_trajread *r, const char *dir, const char *prefix)
{
    memset(r, 0, sizeof *r);
    r->cur = SIZE_MAX;
    if (snprintf(r->dir, sizeof r->dir, "%s", dir) >= (int)sizeof r->dir)
        return fail(r, DEM_EINVAL, "path too long: '%.100s'", dir);
    int rc = list_segments(r, dir, prefix);
    if (rc) {
        dem_trajread_close(r);
        return rc;
    }
    return open_common(r);
}

int dem_trajread_open_file(struct dem_trajread *r, const char *path)
{
    memset(r, 0, sizeof *r);
    r->cur = SIZE_MAX;
    r->segs = calloc(1, sizeof *r->segs);
    if (!r->segs)
        return fail(r, DEM_ENOMEM, "out of memory");
    r->n_segs = 1;
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    if (strlen(base) >= sizeof r->segs->name ||
        snprintf(r->dir, sizeof r->dir, "%.*s", slash ? (int)(slash - path) : 0, path) >=
            (int)sizeof r->dir) {
        dem_trajread_close(r);
        return fail(r, DEM_EINVAL, "path too long: '%.100s'", path);
    }
    snprintf(r->segs->name, sizeof r->segs->name, "%s", base);
    if (!slash)
        r->dir[0] = '\0';
    return open_common(r);
}

int dem_trajread_frame(struct dem_trajread *r, uint64_t t, double *pos, struct dem_frame *f)
{
    if (t >= r->n_frames)
        return fail(r, DEM_EINVAL, "frame beyond the end of the trajectory");
    size_t k = r->cur != SIZE_MAX ? r->cur : 0;
    while (t < r->segs[k].first)
        k--;
    while (t >= r->segs[k].first + r->segs[k].n_frames)
        k++;
    if (k != r->cur) {
        int rc = open_segment(r, k, 0);
        if (!rc)
            rc = read_scalars(r);
        if (rc) {
            close_current(r);
            return rc;
        }
    }
    const size_t row = (size_t)(t - r->segs[k].first);
    if (f)
        *f = r->frames[row];
    if (!pos)
        return DEM_OK;
    return dem_h5_read_rows(r->h5, "/particles/all/position/value", H5T_NATIVE_DOUBLE, row, 1,
                            2 * r->n, pos);
}
