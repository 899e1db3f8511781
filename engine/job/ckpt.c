/* ckpt.c - checkpoints of a shear job: the complete state at a step boundary, written
 * atomically and verified on load, so that a run killed at any moment resumes to exactly the
 * bits it would have had (schema/checkpoint.md).
 *
 * One field table (table() below) names every array and scalar of the state; the writer and
 * the reader both walk it, so nothing can be saved and not restored. The state is what the
 * next step reads: particle arrays including the forces and torques of the last evaluation
 * (computed with half-step velocities, they cannot be recomputed from the state), every
 * touching pair with its tangential spring, the cell and barostat (H, dH/dt, the boundary's
 * reference positions), the strain phase and counters, and the job's pending output (frames
 * not yet in a trajectory segment, the previous frame's x for Dx2, the cycle's pressure sum).
 * The neighbour list is rebuilt on load: forces do not depend on when it was built (neigh.c).
 * The table stores some structs whole, as arrays of doubles: the asserts below pin those
 * layouts, and each entry's element size is checked against its kind at compile time.
 * No random numbers are drawn after the packing is made, so there is no generator state.
 *
 * Verification: the file starts with a 512-byte user block (HDF5 skips it) holding the size and
 * the CRC-32 of everything after it; the state's own CRC-32 over the table is an attribute. A
 * truncated file, any flipped byte, or a state that reads back differently fails the load.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "dem_h5.h"
#include "job_internal.h"

#define CKPT_FORMAT "demq-checkpoint"
#define CKPT_VERSION 1
#define CKPT_USERBLOCK DEMQ_CKPT_USERBLOCK
#define CKPT_MAGIC DEMQ_CKPT_MAGIC
#define CKPT_KEEP 2

enum kind { K_F64, K_U64, K_I64, K_I32, K_U32, K_U8 };

struct field {
    const char *name;
    enum kind kind;
    void *data;
    size_t count;
};

#define KIND_SIZE(k) ((k) == K_U8 ? 1u : ((k) == K_I32 || (k) == K_U32) ? 4u : 8u)

static size_t kind_size(enum kind k)
{
    return KIND_SIZE(k);
}

/* the structs the table stores whole, as arrays of doubles */
_Static_assert(sizeof(struct dem_box) == 4 * sizeof(double), "struct dem_box: 4 doubles");
_Static_assert(sizeof(struct dem_law) == 6 * sizeof(double), "struct dem_law: 6 doubles");
_Static_assert(sizeof(struct dem_shear_params) == 5 * sizeof(double),
               "struct dem_shear_params: 5 doubles");
_Static_assert(sizeof(((struct dem_system *)0)->virial) == 4 * sizeof(double), "virial");

static hid_t kind_type(enum kind k)
{
    switch (k) {
    case K_F64:
        return H5T_NATIVE_DOUBLE;
    case K_U64:
        return H5T_NATIVE_UINT64;
    case K_I64:
        return H5T_NATIVE_INT64;
    case K_I32:
        return H5T_NATIVE_INT32;
    case K_U32:
        return H5T_NATIVE_UINT32;
    default:
        return H5T_NATIVE_UINT8;
    }
}

/* Sizes that shape the table (root attributes, read first). */
struct sizes {
    uint64_t n, n_boundary, n_contacts, strobe_pending, hires_pending;
};

/* Scratch for what the run keeps in other shapes: frames as columns, size_t counters. */
struct scratch {
    uint64_t hires_next, hires_open, hires_stride, strobe_committed;
    uint64_t *strobe_fu, *hires_fu; /* step, cycle per frame */
    double *strobe_ff, *hires_ff;   /* the 11 doubles per frame */
    double *strobe_pos, *hires_pos; /* pending positions */
    struct dem_history hist;
};

#define FRAME_F64 15

static void frames_to_columns(const struct dem_frame *f, size_t m, uint64_t *fu, double *ff)
{
    for (size_t k = 0; k < m; k++) {
        fu[2 * k] = f[k].step;
        fu[2 * k + 1] = f[k].cycle;
        const double v[FRAME_F64] = {f[k].time,
                                     f[k].gamma,
                                     f[k].L,
                                     f[k].H,
                                     f[k].phi,
                                     f[k].pressure,
                                     f[k].pressure_mean,
                                     f[k].sigma_xy,
                                     f[k].z,
                                     f[k].rattler_fraction,
                                     f[k].dx2,
                                     f[k].pressure_min,
                                     f[k].pressure_p05,
                                     f[k].pressure_p95,
                                     f[k].pressure_max};
        memcpy(ff + FRAME_F64 * k, v, sizeof v);
    }
}

static void columns_to_frames(const uint64_t *fu, const double *ff, size_t m, struct dem_frame *f)
{
    for (size_t k = 0; k < m; k++) {
        const double *v = ff + FRAME_F64 * k;
        f[k] = (struct dem_frame){.step = fu[2 * k],
                                  .cycle = fu[2 * k + 1],
                                  .time = v[0],
                                  .gamma = v[1],
                                  .L = v[2],
                                  .H = v[3],
                                  .phi = v[4],
                                  .pressure = v[5],
                                  .pressure_mean = v[6],
                                  .sigma_xy = v[7],
                                  .z = v[8],
                                  .rattler_fraction = v[9],
                                  .dx2 = v[10],
                                  .pressure_min = v[11],
                                  .pressure_p05 = v[12],
                                  .pressure_p95 = v[13],
                                  .pressure_max = v[14]};
    }
}

#define MAX_FIELDS 100

/* Entry k of the table, if it fits (the caller refuses a table that did not). */
static size_t add(struct field *f, size_t k, const char *name, enum kind kind, void *data,
                  size_t count)
{
    if (k < MAX_FIELDS)
        f[k] = (struct field){name, kind, data, count};
    return k + 1;
}

/* The field table: every piece of state, in one place. Returns the number of fields, more
 * than MAX_FIELDS if f was too short. */
static size_t table(struct dem_job *r, struct scratch *c, const struct sizes *z, struct field *f)
{
    struct dem_system *s = &r->s;
    struct dem_shear *sh = &r->sh;
    const size_t n = z->n, nb = z->n_boundary, nc = z->n_contacts;
    const size_t sp = z->strobe_pending, hp = z->hires_pending;
    size_t k = 0;
/* cnt elements of the kind at ptr; FS: a struct of cnt of them, stored whole */
#define F(nm, kd, ptr, cnt)                                                                        \
    do {                                                                                           \
        _Static_assert(sizeof(*(ptr)) == KIND_SIZE(kd), "field " nm ": not of kind " #kd);         \
        k = add(f, k, nm, kd, (void *)(ptr), (cnt));                                               \
    } while (0)
#define FS(nm, kd, ptr, cnt)                                                                       \
    do {                                                                                           \
        _Static_assert(sizeof(*(ptr)) == (cnt)*KIND_SIZE(kd), "field " nm ": layout");             \
        k = add(f, k, nm, kd, (void *)(ptr), (cnt));                                               \
    } while (0)
    /* the system */
    F("step", K_U64, &s->step, 1);
    FS("box", K_F64, &s->box, 4);
    FS("law", K_F64, &s->law, 6);
    F("gx", K_F64, &s->gx, 1);
    F("gy", K_F64, &s->gy, 1);
    F("damping", K_F64, &s->damping, 1);
    F("virial", K_F64, s->virial, 4);
    F("virial_driven", K_F64, s->virial_driven, 4);
    F("x", K_F64, s->x, n);
    F("y", K_F64, s->y, n);
    F("vx", K_F64, s->vx, n);
    F("vy", K_F64, s->vy, n);
    F("omega", K_F64, s->w, n);
    F("fx", K_F64, s->fx, n);
    F("fy", K_F64, s->fy, n);
    F("torque", K_F64, s->tq, n);
    F("radius", K_F64, s->r, n);
    F("image_x", K_I32, s->ix, n);
    F("image_y", K_I32, s->iy, n);
    F("id", K_I64, s->id, n);
    F("type", K_I32, s->type, n);
    F("is_driven", K_U8, s->is_driven, n);
    F("contact_pair", K_U32, c->hist.pair, 2 * nc);
    F("contact_spring", K_F64, c->hist.spring, 2 * nc);
    /* the cell, the strain and the barostat */
    FS("shear_params", K_F64, &sh->p, 5);
    F("L", K_F64, &sh->L, 1);
    F("H0", K_F64, &sh->H0, 1);
    F("xc", K_F64, &sh->xc, 1);
    F("yc", K_F64, &sh->yc, 1);
    F("boundary", K_U32, sh->boundary, nb);
    F("boundary_x0", K_F64, sh->bx0, nb);
    F("boundary_Y", K_F64, sh->bY, nb);
    F("mobile_area_fraction", K_F64, &sh->mobile_area_fraction, 1);
    F("disk_area", K_F64, &sh->disk_area, 1);
    F("n_quarter", K_U64, &sh->n_quarter, 1);
    F("dgamma", K_F64, &sh->dgamma, 1);
    F("t_acoustic", K_F64, &sh->t_acoustic, 1);
    F("t_cycle", K_F64, &sh->t_cycle, 1);
    F("barostat_time", K_F64, &sh->tau_p, 1);
    F("cycle", K_U64, &sh->cycle, 1);
    F("k", K_U64, &sh->k, 1);
    F("H", K_F64, &sh->H, 1);
    F("hdot", K_F64, &sh->hdot, 1);
    F("hrate_integral", K_F64, &sh->hrate_integral, 1);
    F("gamma", K_F64, &sh->gamma, 1);
    F("p_mobile", K_F64, &sh->p_mobile, 1);
    F("sxy_mobile", K_F64, &sh->sxy_mobile, 1);
    /* the pressure band: this cycle's and the run's (shear.c), P at the frames */
    F("band_cycle_min", K_F64, &sh->band_cycle.min, 1);
    F("band_cycle_max", K_F64, &sh->band_cycle.max, 1);
    F("band_cycle_sum", K_F64, &sh->band_cycle.sum, 1);
    F("band_cycle_n", K_U64, &sh->band_cycle.n, 1);
    F("band_cycle_hist", K_U64, sh->band_cycle.hist, DEM_SHEAR_BAND_BINS);
    F("band_all_min", K_F64, &sh->band_all.min, 1);
    F("band_all_max", K_F64, &sh->band_all.max, 1);
    F("band_all_sum", K_F64, &sh->band_all.sum, 1);
    F("band_all_n", K_U64, &sh->band_all.n, 1);
    F("band_all_hist", K_U64, sh->band_all.hist, DEM_SHEAR_BAND_BINS);
    F("frame_p_min", K_F64, &sh->frame_p_min, 1);
    F("frame_p_max", K_F64, &sh->frame_p_max, 1);
    F("frame_p_sum", K_F64, &sh->frame_p_sum, 1);
    F("n_frames", K_U64, &sh->n_frames, 1);
    F("n_frames_within", K_U64, &sh->n_frames_within, 1);
    F("n_cycles", K_U64, &sh->n_cycles, 1);
    F("n_cycles_within", K_U64, &sh->n_cycles_within, 1);
    /* the job's pending output */
    F("prev_x", K_F64, r->prev_x, n);
    F("p_sum", K_F64, &r->p_sum, 1);
    F("p_count", K_U64, &r->p_count, 1);
    F("last_p_mean", K_F64, &r->last_p_mean, 1);
    F("strobe_committed", K_U64, &c->strobe_committed, 1);
    F("strobe_frame_u64", K_U64, c->strobe_fu, 2 * sp);
    F("strobe_frame_f64", K_F64, c->strobe_ff, FRAME_F64 * sp);
    F("strobe_position", K_F64, c->strobe_pos, 2 * n * sp);
    F("hires_next", K_U64, &c->hires_next, 1);
    F("hires_open", K_U64, &c->hires_open, 1);
    F("hires_stride", K_U64, &c->hires_stride, 1);
    F("hires_frame_u64", K_U64, c->hires_fu, 2 * hp);
    F("hires_frame_f64", K_F64, c->hires_ff, FRAME_F64 * hp);
    F("hires_position", K_F64, c->hires_pos, 2 * n * hp);
#undef F
#undef FS
    return k;
}

static void scratch_release(struct scratch *c)
{
    free(c->strobe_fu);
    free(c->hires_fu);
    free(c->strobe_ff);
    free(c->hires_ff);
    free(c->strobe_pos);
    free(c->hires_pos);
    dem_history_release(&c->hist);
    memset(c, 0, sizeof *c);
}

static int scratch_alloc(struct scratch *c, const struct sizes *z)
{
    const size_t sp = z->strobe_pending, hp = z->hires_pending, n = z->n;
    c->strobe_fu = malloc((2 * sp + 1) * sizeof *c->strobe_fu);
    c->hires_fu = malloc((2 * hp + 1) * sizeof *c->hires_fu);
    c->strobe_ff = malloc((FRAME_F64 * sp + 1) * sizeof *c->strobe_ff);
    c->hires_ff = malloc((FRAME_F64 * hp + 1) * sizeof *c->hires_ff);
    c->strobe_pos = malloc((2 * n * sp + 1) * sizeof *c->strobe_pos);
    c->hires_pos = malloc((2 * n * hp + 1) * sizeof *c->hires_pos);
    return c->strobe_fu && c->hires_fu && c->strobe_ff && c->hires_ff && c->strobe_pos &&
                   c->hires_pos
               ? 0
               : -1;
}

static uLong table_crc(const struct field *f, size_t nf)
{
    uLong crc = crc32(0L, Z_NULL, 0);
    for (size_t k = 0; k < nf; k++)
        if (f[k].count)
            crc = crc32_z(crc, (const Bytef *)f[k].data, f[k].count * kind_size(f[k].kind));
    return crc;
}

static int ckpt_dir(struct dem_job *j, char *out)
{
    return dem_jobdir_path(j, out, j->dir, DEMQ_JOB_CHECKPOINTS);
}

/* CRC-32 of the file from offset CKPT_USERBLOCK to its end, and its size. */
static int file_crc(int fd, uLong *crc, uint64_t *size)
{
    struct stat st;
    if (fstat(fd, &st) != 0)
        return -1;
    *size = (uint64_t)st.st_size;
    uLong c = crc32(0L, Z_NULL, 0);
    static unsigned char buf[1 << 16];
    off_t off = CKPT_USERBLOCK;
    for (;;) {
        ssize_t got = pread(fd, buf, sizeof buf, off);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0)
            return -1;
        if (got == 0)
            break;
        c = crc32_z(c, buf, (size_t)got);
        off += got;
    }
    *crc = c;
    return 0;
}

/* A checkpoint in the directory: its step and file name (the contract's). */
struct listed {
    uint64_t step;
    char name[64];
};

static int newest_first(const void *a, const void *b)
{
    const uint64_t x = ((const struct listed *)a)->step, y = ((const struct listed *)b)->step;
    return (x < y) - (x > y);
}

/* The checkpoints in dir (demq_checkpoint_step: not the .tmp of a write in progress, not the
 * .damaged set aside), newest (highest step) first, in *out (caller frees); how many, or -1
 * when out of memory. */
static long list_checkpoints(const char *dir, struct listed **out)
{
    *out = NULL;
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    size_t m = 0, cap = 0;
    struct dirent *e;
    uint64_t step;
    while ((e = readdir(d)) != NULL) {
        if (!demq_checkpoint_step(e->d_name, &step) || strlen(e->d_name) >= sizeof(*out)->name)
            continue;
        if (m == cap) {
            cap = cap ? 2 * cap : 8;
            struct listed *l = realloc(*out, cap * sizeof *l);
            if (!l) {
                closedir(d);
                free(*out);
                *out = NULL;
                return -1;
            }
            *out = l;
        }
        (*out)[m].step = step;
        snprintf((*out)[m++].name, sizeof(*out)->name, "%s", e->d_name);
    }
    closedir(d);
    if (m)
        qsort(*out, m, sizeof **out, newest_first);
    return (long)m;
}

/* Keeps the newest CKPT_KEEP checkpoints. */
static void prune(const char *dir)
{
    struct listed *l;
    const long m = list_checkpoints(dir, &l);
    char path[PATH_MAX];
    for (long i = CKPT_KEEP; i < m; i++)
        if (!demq_path_join(path, sizeof path, dir, l[i].name))
            unlink(path);
    free(l);
}

/* The user block of a finished image: magic, size and CRC-32 of the bytes after the block,
 * and for a jam (ctx: its DEM step, a const uint64_t *) the jam's step. */
static void fill_userblock(unsigned char *image, size_t size, void *ctx)
{
    uLong crc = crc32(0L, Z_NULL, 0);
    if (size > CKPT_USERBLOCK)
        crc = crc32_z(crc, image + CKPT_USERBLOCK, size - CKPT_USERBLOCK);
    char ub[CKPT_USERBLOCK];
    memset(ub, 0, sizeof ub);
    int len = snprintf(ub, sizeof ub, "%ssize %llu\ncrc32 %08lx\n", CKPT_MAGIC,
                       (unsigned long long)size, (unsigned long)crc);
    if (ctx && len > 0 && (size_t)len < sizeof ub)
        snprintf(ub + len, sizeof ub - (size_t)len, "%s %llu\n", DEMQ_CKPT_JAM_STEP,
                 (unsigned long long)*(const uint64_t *)ctx);
    memcpy(image, ub, sizeof ub);
}

/* The scratch copies of the state a checkpoint holds in other shapes. */
static int gather(struct dem_job *r, struct scratch *c, struct sizes *z)
{
    memset(c, 0, sizeof *c);
    *z = (struct sizes){.n = r->s.n,
                        .n_boundary = r->sh.n_boundary,
                        .strobe_pending = r->strobe.n_pending,
                        .hires_pending = r->is_hires_open ? r->hires.n_pending : 0};
    int rc = dem_history_collect(&r->s, &c->hist);
    z->n_contacts = c->hist.n;
    if (rc || scratch_alloc(c, z)) {
        scratch_release(c);
        return DEM_ENOMEM;
    }
    c->hires_next = r->hires_next;
    c->hires_open = (uint64_t)r->is_hires_open;
    c->hires_stride = r->hires_stride;
    c->strobe_committed = r->strobe.n_committed;
    frames_to_columns(r->strobe.frames, z->strobe_pending, c->strobe_fu, c->strobe_ff);
    memcpy(c->strobe_pos, r->strobe.pos, 2 * z->n * z->strobe_pending * sizeof(double));
    if (z->hires_pending) {
        frames_to_columns(r->hires.frames, z->hires_pending, c->hires_fu, c->hires_ff);
        memcpy(c->hires_pos, r->hires.pos, 2 * z->n * z->hires_pending * sizeof(double));
    }
    return DEM_OK;
}

/* A root attribute of a checkpoint file: its counts. */
struct count_attr {
    const char *name;
    uint64_t value;
};

/* A checkpoint file tmp, the shear job's or the jam's: the user block, the root attributes
 * (format, versions, the job's parameters, the counts), then the table under group, with the
 * failure points ckpt.write, .fsync and .close (fault builds). */
static int write_table_file(struct dem_job *j, const char *tmp, const char *format,
                            uint64_t version, const uint64_t *jam_step, const struct count_attr *a,
                            size_t na, const char *group, const struct field *f, size_t nf,
                            char *msg, size_t n_msg)
{
    struct dem_h5 h;
    size_t bytes = 1u << 18; /* the state plus room for HDF5's metadata */
    for (size_t k = 0; k < nf; k++)
        bytes += f[k].count * kind_size(f[k].kind);
    int rc = dem_h5_create_userblock(&h, tmp, CKPT_USERBLOCK, bytes, msg, n_msg);
    if (rc)
        return rc;
    h.fill = fill_userblock; /* the image gets its size and checksum before it is written */
    h.fill_ctx = (void *)jam_step;
    h.fault = "ckpt";
    char *pj = json_dumps(j->params_json, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    dem_h5_attr_string(&h, "/", "format", format);
    dem_h5_attr_u64(&h, "/", "format_version", version);
    dem_h5_attr_string(&h, "/", "engine_version", DEM_VERSION);
    dem_h5_attr_string(&h, "/", "params", pj ? pj : "{}");
    free(pj);
    for (size_t k = 0; k < na; k++)
        dem_h5_attr_u64(&h, "/", a[k].name, a[k].value);
    dem_h5_attr_u64(&h, "/", "state_crc32", (uint64_t)table_crc(f, nf));
    dem_h5_group(&h, group);
    for (size_t k = 0; k < nf; k++) {
        char name[128];
        snprintf(name, sizeof name, "%s/%s", group, f[k].name);
        dem_h5_write(&h, name, kind_type(f[k].kind), f[k].count, 0, f[k].data);
    }
    return dem_h5_close(&h);
}

/* The checkpoint file tmp: root attributes, then the table under /state. */
static int write_file(struct dem_job *r, const char *tmp, const struct sizes *z,
                      const struct field *f, size_t nf, char *msg, size_t n_msg)
{
    const struct count_attr a[] = {{"n", z->n},
                                   {"n_boundary", z->n_boundary},
                                   {"n_contacts", z->n_contacts},
                                   {"strobe_pending", z->strobe_pending},
                                   {"hires_pending", z->hires_pending}};
    return write_table_file(r, tmp, CKPT_FORMAT, CKPT_VERSION, NULL, a, sizeof a / sizeof a[0],
                            "/state", f, nf, msg, n_msg);
}

int dem_ckpt_write(struct dem_job *r)
{
    char dir[PATH_MAX], name[64], path[PATH_MAX], tmp[PATH_MAX], msg[512];
    int rc = ckpt_dir(r, dir);
    if (!rc && demq_checkpoint_name(name, sizeof name, r->s.step))
        rc = DEM_EINVAL;
    if (!rc)
        rc = dem_jobdir_path(r, path, dir, name);
    if (!rc && snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
        rc = dem_jobdir_fail(r, DEM_EINVAL, "path too long: '%s.tmp'", path);
    if (rc)
        return rc;
    if (mkdir(dir, 0777) != 0 && errno != EEXIST)
        return dem_jobdir_fail(r, DEM_EIO, "cannot make '%s': %s", dir, strerror(errno));
    struct scratch c;
    struct sizes z;
    if (gather(r, &c, &z))
        return dem_jobdir_fail(r, DEM_ENOMEM, "out of memory for a checkpoint");
    struct field f[MAX_FIELDS];
    const size_t nf = table(r, &c, &z, f);
    if (nf > MAX_FIELDS) {
        snprintf(msg, sizeof msg, "the field table has %zu fields, more than %d", nf, MAX_FIELDS);
        rc = DEM_EINVAL;
    } else {
        rc = write_file(r, tmp, &z, f, nf, msg, sizeof msg);
    }
    scratch_release(&c);
    /* failure points ckpt.rename, .dirsync */
    if (!rc && dem_file_commit_named(tmp, path, "ckpt", msg, sizeof msg) != DEM_OK)
        rc = DEM_EIO;
    if (rc) {
        unlink(tmp);
        return dem_jobdir_fail(r, rc == DEM_ENOMEM ? rc : DEM_EIO,
                               "checkpoint at step %llu not written: %s; the previous "
                               "checkpoint is intact",
                               (unsigned long long)r->s.step, msg);
    }
    r->n_checkpoints++;
    struct stat st;
    if (stat(path, &st) == 0)
        r->checkpoint_bytes = (uint64_t)st.st_size;
    prune(dir);
    return DEM_OK;
}

/* Verifies the user block of path: 0, or -1 with the reason in why. */
static int verify_file(const char *path, char *why, size_t size)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0) {
        snprintf(why, size, "cannot open: %s", strerror(errno));
        return -1;
    }
    char ub[CKPT_USERBLOCK + 1];
    ssize_t got = pread(fd, ub, CKPT_USERBLOCK, 0);
    ub[got > 0 ? got : 0] = '\0';
    unsigned long long want_size = 0;
    unsigned long want_crc = 0;
    uLong crc = 0;
    uint64_t size_now = 0;
    int rc = -1;
    if (got != CKPT_USERBLOCK || strncmp(ub, CKPT_MAGIC, strlen(CKPT_MAGIC)) != 0 ||
        sscanf(ub + strlen(CKPT_MAGIC), "size %llu\ncrc32 %lx\n", &want_size, &want_crc) != 2)
        snprintf(why, size, "no valid header (not a checkpoint, or damaged)");
    else if (file_crc(fd, &crc, &size_now) != 0)
        snprintf(why, size, "cannot read: %s", strerror(errno));
    else if (size_now != want_size)
        snprintf(why, size, "truncated or extended: %llu bytes, written as %llu",
                 (unsigned long long)size_now, want_size);
    else if (crc != want_crc)
        snprintf(why, size, "checksum mismatch (crc32 %08lx, written as %08lx)", (unsigned long)crc,
                 want_crc);
    else
        rc = 0;
    close(fd);
    return rc;
}

static int set_pending(struct dem_traj *t, const double *pos, const uint64_t *fu, const double *ff,
                       size_t m)
{
    struct dem_frame *fr = malloc((m + 1) * sizeof *fr);
    if (!fr)
        return -1;
    columns_to_frames(fu, ff, m, fr);
    int rc = dem_traj_set_pending(t, pos, fr, m);
    free(fr);
    return rc;
}

/* The root attributes: the sizes, and whether the file is a checkpoint of this job. */
static int read_header(struct dem_job *r, struct dem_h5 *h, struct sizes *z, uint64_t *crc_want,
                       char *why, size_t size)
{
    char format[64] = "";
    uint64_t version = 0;
    dem_h5_get_string(h, "/", "format", format, sizeof format);
    dem_h5_get_u64(h, "/", "format_version", &version);
    dem_h5_get_u64(h, "/", "n", &z->n);
    dem_h5_get_u64(h, "/", "n_boundary", &z->n_boundary);
    dem_h5_get_u64(h, "/", "n_contacts", &z->n_contacts);
    dem_h5_get_u64(h, "/", "strobe_pending", &z->strobe_pending);
    dem_h5_get_u64(h, "/", "hires_pending", &z->hires_pending);
    dem_h5_get_u64(h, "/", "state_crc32", crc_want);
    /* the job's parameters as the checkpoint recorded them must be this job's */
    char *pj = json_dumps(r->params_json, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    char *stored = malloc(1 << 16);
    const int same_job = pj && stored && !dem_h5_get_string(h, "/", "params", stored, 1 << 16) &&
                         strcmp(pj, stored) == 0;
    free(pj);
    free(stored);
    if (h->failed || strcmp(format, CKPT_FORMAT) != 0 || version != CKPT_VERSION ||
        z->n != r->p.n || z->n_boundary > z->n || !same_job) {
        if (!h->failed)
            snprintf(why, size,
                     "not a checkpoint of this job's parameters, format or engine "
                     "version");
        return -1;
    }
    return 0;
}

/* Room for the state of sizes z in r and c. */
static int alloc_state(struct dem_job *r, struct scratch *c, const struct sizes *z)
{
    struct dem_shear *sh = &r->sh;
    memset(sh, 0, sizeof *sh);
    int rc = dem_system_init(&r->s, (size_t)z->n);
    sh->n_boundary = (size_t)z->n_boundary;
    sh->boundary = malloc((z->n_boundary + 1) * sizeof *sh->boundary);
    sh->bx0 = malloc((z->n_boundary + 1) * sizeof *sh->bx0);
    sh->bY = malloc((z->n_boundary + 1) * sizeof *sh->bY);
    r->prev_x = malloc((z->n + 1) * sizeof *r->prev_x);
    rc |= dem_shear_alloc_bands(sh);
    c->hist.n = (size_t)z->n_contacts;
    c->hist.pair = malloc((2 * z->n_contacts + 1) * sizeof *c->hist.pair);
    c->hist.spring = malloc((2 * z->n_contacts + 1) * sizeof *c->hist.spring);
    return rc || !sh->boundary || !sh->bx0 || !sh->bY || !r->prev_x || !c->hist.pair ||
                   !c->hist.spring || scratch_alloc(c, z)
               ? -1
               : 0;
}

/* The job's pending output as the checkpoint saved it: the trajectory writers. */
static int restore_output(struct dem_job *r, const struct scratch *c, const struct sizes *z)
{
    if (dem_record_open_strobe(r))
        return -1;
    r->hires_next = (size_t)c->hires_next;
    r->hires_stride = c->hires_stride;
    r->strobe.n_committed = c->strobe_committed;
    int rc = set_pending(&r->strobe, c->strobe_pos, c->strobe_fu, c->strobe_ff,
                         (size_t)z->strobe_pending);
    if (!rc && c->hires_open) {
        rc = dem_record_open_hires(r);
        if (!rc)
            rc = set_pending(&r->hires, c->hires_pos, c->hires_fu, c->hires_ff,
                             (size_t)z->hires_pending);
    }
    return rc;
}

/* Loads one verified checkpoint into r (system, cell, pending output): 0, or -1 with the
 * reason in why. */
static int load(struct dem_job *r, const char *path, char *why, size_t size)
{
    struct dem_h5 h;
    if (dem_h5_open(&h, path, why, size))
        return -1;
    struct sizes z;
    uint64_t crc_want = 0;
    struct scratch c;
    memset(&c, 0, sizeof c);
    if (read_header(r, &h, &z, &crc_want, why, size)) {
        dem_h5_close(&h);
        return -1;
    }
    if (alloc_state(r, &c, &z)) {
        snprintf(why, size, "out of memory");
        dem_h5_close(&h);
        scratch_release(&c);
        return -1;
    }
    struct field f[MAX_FIELDS];
    const size_t nf = table(r, &c, &z, f);
    for (size_t k = 0; k < nf && k < MAX_FIELDS && !h.failed; k++) {
        char name[128];
        snprintf(name, sizeof name, "/state/%s", f[k].name);
        dem_h5_read(&h, name, kind_type(f[k].kind), f[k].count, 0, f[k].data);
    }
    int rc = dem_h5_close(&h);
    if (rc) {
        /* why holds the message */
    } else if (nf > MAX_FIELDS) {
        snprintf(why, size, "the field table has %zu fields, more than %d", nf, MAX_FIELDS);
        rc = -1;
    } else if ((uint64_t)table_crc(f, nf) != crc_want) {
        snprintf(why, size, "the state read back does not match its checksum");
        rc = -1;
    } else if ((rc = dem_system_restore(&r->s, r->p.skin, &c.hist)) != DEM_OK) {
        snprintf(why, size, "%s", r->s.errmsg);
    } else if ((rc = restore_output(r, &c, &z)) != 0) {
        snprintf(why, size, "cannot restore the pending trajectory frames: %s", r->errmsg);
    }
    scratch_release(&c);
    return rc ? -1 : 0;
}

static void unload(struct dem_job *r)
{
    if (r->s.n)
        dem_system_release(&r->s);
    memset(&r->s, 0, sizeof r->s);
    dem_shear_release(&r->sh);
    free(r->prev_x);
    r->prev_x = NULL;
    dem_traj_release(&r->strobe);
    if (r->is_hires_open)
        dem_traj_release(&r->hires);
    r->is_hires_open = 0;
}

/* Tries one checkpoint: 1 loaded; 0 not usable (unloaded, set aside as .damaged, noted). */
static int try_one(struct dem_job *r, const char *path, int is_last)
{
    char why[PATH_MAX + 256], aside[PATH_MAX + 16];
    if (verify_file(path, why, sizeof why) == 0 && load(r, path, why, sizeof why) == 0) {
        dem_jobdir_note(r, "resuming from '%s' (cycle %llu, step %llu)", path,
                        (unsigned long long)r->sh.cycle, (unsigned long long)r->s.step);
        return 1;
    }
    unload(r);
    /* set aside (kept for inspection, no longer counted among the newest two) */
    snprintf(aside, sizeof aside, "%s.damaged", path);
    const int moved = rename(path, aside) == 0;
    dem_jobdir_note(r, "checkpoint '%s' is not usable (%s)%s%s", path, why,
                    moved ? ", set aside as .damaged" : "",
                    is_last ? "" : "; trying the previous one");
    return 0;
}

int dem_ckpt_resume(struct dem_job *r)
{
    char dir[PATH_MAX], path[PATH_MAX];
    int rc = ckpt_dir(r, dir);
    if (rc)
        return rc;
    struct listed *l;
    const long m = list_checkpoints(dir, &l);
    if (m < 0)
        return dem_jobdir_fail(r, DEM_ENOMEM, "out of memory listing '%s'", dir);
    for (long i = 0; i < m && rc == 0; i++) {
        rc = dem_jobdir_path(r, path, dir, l[i].name);
        if (!rc)
            rc = try_one(r, path, i + 1 == m);
    }
    free(l);
    if (rc == 0 && m)
        dem_jobdir_note(r, "no valid checkpoint in '%s': starting over", dir);
    return rc;
}

/* ---- jamming: DIR/jam-checkpoint.h5 -----------------------------------------------------
 *
 * A jam in progress (struct dem_jam: the packing being made, the state before the last
 * increment while it is relaxed or bisected, the protocol's phase, bracket and counters, and
 * the relaxation's FIRE state), saved when the job is stopped while jamming (and every
 * checkpoint_wall_s of jamming), so that a stopped jam resumes to the bits of an uninterrupted
 * one. The same user block and state checksum as the shear checkpoints; one file, replaced
 * atomically, removed once the packing is written. The jam's parameters are the job's
 * (params.json, which the file records and must match) with the protocol's defaults. */

#define JAM_FORMAT "demq-jam-checkpoint"
#define JAM_VERSION 1
#define JAM_FIELDS 64

struct jam_sizes {
    uint64_t n, has_before, n_contacts, n_contacts_before;
};

/* The springs of s and of before, as the table stores them. */
struct jam_scratch {
    struct dem_history hs, hb;
};

_Static_assert(sizeof(((struct dem_jam_result *)0)->sigma) == 4 * sizeof(double), "sigma");

static size_t jam_table(struct dem_jam *jam, struct jam_scratch *c, const struct jam_sizes *z,
                        struct field *f)
{
    struct dem_system *s = &jam->s, *b = &jam->before;
    const size_t n = z->n, nb = z->has_before ? z->n : 0;
    size_t k = 0;
#define F(nm, kd, ptr, cnt)                                                                        \
    do {                                                                                           \
        _Static_assert(sizeof(*(ptr)) == KIND_SIZE(kd), "field " nm ": not of kind " #kd);         \
        k = add(f, k, nm, kd, (void *)(ptr), (cnt));                                               \
    } while (0)
#define FS(nm, kd, ptr, cnt)                                                                       \
    do {                                                                                           \
        _Static_assert(sizeof(*(ptr)) == (cnt)*KIND_SIZE(kd), "field " nm ": layout");             \
        k = add(f, k, nm, kd, (void *)(ptr), (cnt));                                               \
    } while (0)
/* a system's state: what dem_system_restore does not derive */
#define SYSTEM(pf, sys, hist, cnt, ncontacts)                                                      \
    do {                                                                                           \
        F(pf "step", K_U64, &(sys)->step, 1);                                                      \
        FS(pf "box", K_F64, &(sys)->box, 4);                                                       \
        FS(pf "law", K_F64, &(sys)->law, 6);                                                       \
        F(pf "damping", K_F64, &(sys)->damping, 1);                                                \
        F(pf "virial", K_F64, (sys)->virial, 4);                                                   \
        F(pf "virial_driven", K_F64, (sys)->virial_driven, 4);                                     \
        F(pf "x", K_F64, (sys)->x, cnt);                                                           \
        F(pf "y", K_F64, (sys)->y, cnt);                                                           \
        F(pf "vx", K_F64, (sys)->vx, cnt);                                                         \
        F(pf "vy", K_F64, (sys)->vy, cnt);                                                         \
        F(pf "omega", K_F64, (sys)->w, cnt);                                                       \
        F(pf "fx", K_F64, (sys)->fx, cnt);                                                         \
        F(pf "fy", K_F64, (sys)->fy, cnt);                                                         \
        F(pf "torque", K_F64, (sys)->tq, cnt);                                                     \
        F(pf "radius", K_F64, (sys)->r, cnt);                                                      \
        F(pf "image_x", K_I32, (sys)->ix, cnt);                                                    \
        F(pf "image_y", K_I32, (sys)->iy, cnt);                                                    \
        F(pf "id", K_I64, (sys)->id, cnt);                                                         \
        F(pf "type", K_I32, (sys)->type, cnt);                                                     \
        F(pf "is_driven", K_U8, (sys)->is_driven, cnt);                                            \
        F(pf "contact_pair", K_U32, (hist)->pair, 2 * (ncontacts));                                \
        F(pf "contact_spring", K_F64, (hist)->spring, 2 * (ncontacts));                            \
    } while (0)
    SYSTEM("s_", s, &c->hs, n, z->n_contacts);
    if (z->has_before)
        SYSTEM("before_", b, &c->hb, nb, z->n_contacts_before);
    F("phase", K_U32, &jam->phase, 1);
    F("phi", K_F64, &jam->phi, 1);
    F("k_grid", K_U64, &jam->k_grid, 1);
    F("phi_before", K_F64, &jam->phi_before, 1);
    F("increment", K_F64, &jam->increment, 1);
    F("lo", K_F64, &jam->lo, 1);
    F("hi", K_F64, &jam->hi, 1);
    F("n_bisect", K_U64, &jam->n_bisect, 1);
    F("relaxed_pressure", K_F64, &jam->relaxed_pressure, 1);
    F("relax_force_tol", K_F64, &jam->rx.force_tol, 1);
    F("relax_max_steps", K_U64, &jam->rx.max_steps, 1);
    F("relax_k", K_U64, &jam->rx.k, 1);
    F("relax_dt", K_F64, &jam->rx.dt, 1);
    F("relax_alpha", K_F64, &jam->rx.alpha, 1);
    F("relax_n_positive", K_U64, &jam->rx.n_positive, 1);
    F("n_compressions", K_U64, &jam->r.n_compressions, 1);
    F("n_jumps", K_U64, &jam->r.n_jumps, 1);
    F("n_relaxations", K_U64, &jam->r.n_relaxations, 1);
    F("n_dem_steps", K_U64, &jam->r.n_dem_steps, 1);
    F("n_bisections", K_U64, &jam->r.n_bisections, 1);
#undef SYSTEM
#undef F
#undef FS
    return k;
}

static int jam_path(struct dem_job *j, char *out)
{
    return dem_jobdir_path(j, out, j->dir, DEMQ_JOB_JAM_CHECKPOINT);
}

static void jam_scratch_release(struct jam_scratch *c)
{
    dem_history_release(&c->hs);
    dem_history_release(&c->hb);
}

static int jam_write_file(struct dem_job *j, const struct dem_jam *jam, const char *tmp,
                          const struct jam_sizes *z, const struct field *f, size_t nf, char *msg,
                          size_t n_msg)
{
    const struct count_attr a[] = {{"n", z->n},
                                   {"has_before", z->has_before},
                                   {"n_contacts", z->n_contacts},
                                   {"n_contacts_before", z->n_contacts_before}};
    return write_table_file(j, tmp, JAM_FORMAT, JAM_VERSION, &jam->r.n_dem_steps, a,
                            sizeof a / sizeof a[0], "/jam", f, nf, msg, n_msg);
}

int dem_ckpt_jam_write(struct dem_job *j, struct dem_jam *jam)
{
    char path[PATH_MAX], tmp[PATH_MAX], msg[512];
    int rc = jam_path(j, path);
    if (!rc && snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp)
        rc = dem_jobdir_fail(j, DEM_EINVAL, "path too long: '%s.tmp'", path);
    if (rc)
        return rc;
    struct jam_scratch c;
    memset(&c, 0, sizeof c);
    struct jam_sizes z = {.n = jam->s.n, .has_before = (uint64_t)jam->has_before};
    rc = dem_history_collect(&jam->s, &c.hs);
    if (!rc && jam->has_before)
        rc = dem_history_collect(&jam->before, &c.hb);
    z.n_contacts = c.hs.n;
    z.n_contacts_before = c.hb.n;
    struct field f[JAM_FIELDS];
    size_t nf = 0;
    if (rc) {
        snprintf(msg, sizeof msg, "out of memory");
    } else if ((nf = jam_table(jam, &c, &z, f)) > JAM_FIELDS) {
        snprintf(msg, sizeof msg, "the field table has %zu fields, more than %d", nf, JAM_FIELDS);
        rc = DEM_EINVAL;
    } else {
        rc = jam_write_file(j, jam, tmp, &z, f, nf, msg, sizeof msg);
    }
    jam_scratch_release(&c);
    /* failure points ckpt.rename, .dirsync */
    if (!rc && dem_file_commit_named(tmp, path, "ckpt", msg, sizeof msg) != DEM_OK)
        rc = DEM_EIO;
    if (rc) {
        unlink(tmp);
        return dem_jobdir_fail(j, rc == DEM_ENOMEM ? rc : DEM_EIO,
                               "jamming checkpoint at DEM step %llu not written: %s",
                               (unsigned long long)jam->r.n_dem_steps, msg);
    }
    j->n_checkpoints++;
    struct stat st;
    if (stat(path, &st) == 0)
        j->checkpoint_bytes = (uint64_t)st.st_size;
    return DEM_OK;
}

static int jam_alloc(struct dem_system *s, struct dem_history *h, size_t n, size_t n_contacts)
{
    int rc = dem_system_init(s, n);
    h->n = n_contacts;
    h->pair = malloc((2 * n_contacts + 1) * sizeof *h->pair);
    h->spring = malloc((2 * n_contacts + 1) * sizeof *h->spring);
    return rc || !h->pair || !h->spring ? -1 : 0;
}

/* Loads a verified jamming checkpoint into jam (jam->p set by the caller): 0, or -1 with the
 * reason in why (jam then holds what was allocated: release it). */
static int jam_load(struct dem_job *j, struct dem_jam *jam, const char *path, char *why,
                    size_t size)
{
    struct dem_h5 h;
    if (dem_h5_open(&h, path, why, size))
        return -1;
    char format[64] = "";
    uint64_t version = 0, crc_want = 0;
    struct jam_sizes z = {0};
    dem_h5_get_string(&h, "/", "format", format, sizeof format);
    dem_h5_get_u64(&h, "/", "format_version", &version);
    dem_h5_get_u64(&h, "/", "n", &z.n);
    dem_h5_get_u64(&h, "/", "has_before", &z.has_before);
    dem_h5_get_u64(&h, "/", "n_contacts", &z.n_contacts);
    dem_h5_get_u64(&h, "/", "n_contacts_before", &z.n_contacts_before);
    dem_h5_get_u64(&h, "/", "state_crc32", &crc_want);
    char *pj = json_dumps(j->params_json, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    char *stored = malloc(1 << 16);
    const int same_job = pj && stored && !dem_h5_get_string(&h, "/", "params", stored, 1 << 16) &&
                         strcmp(pj, stored) == 0;
    free(pj);
    free(stored);
    if (h.failed || strcmp(format, JAM_FORMAT) != 0 || version != JAM_VERSION || z.n != jam->p.n ||
        z.has_before > 1 || !same_job) {
        if (!h.failed)
            snprintf(why, size, "not a jamming checkpoint of this job's parameters or format");
        dem_h5_close(&h);
        return -1;
    }
    struct jam_scratch c;
    memset(&c, 0, sizeof c);
    int rc = jam_alloc(&jam->s, &c.hs, (size_t)z.n, (size_t)z.n_contacts);
    if (!rc && z.has_before) {
        jam->has_before = 1;
        rc = jam_alloc(&jam->before, &c.hb, (size_t)z.n, (size_t)z.n_contacts_before);
    }
    if (rc) {
        snprintf(why, size, "out of memory");
        dem_h5_close(&h);
        jam_scratch_release(&c);
        return -1;
    }
    struct field f[JAM_FIELDS];
    const size_t nf = jam_table(jam, &c, &z, f);
    for (size_t k = 0; k < nf && k < JAM_FIELDS && !h.failed; k++) {
        char name[128];
        snprintf(name, sizeof name, "/jam/%s", f[k].name);
        dem_h5_read(&h, name, kind_type(f[k].kind), f[k].count, 0, f[k].data);
    }
    rc = dem_h5_close(&h);
    if (rc) {
        /* why holds the message */
    } else if (nf > JAM_FIELDS) {
        snprintf(why, size, "the field table has %zu fields, more than %d", nf, JAM_FIELDS);
        rc = -1;
    } else if ((uint64_t)table_crc(f, nf) != crc_want) {
        snprintf(why, size, "the state read back does not match its checksum");
        rc = -1;
    } else if (jam->phase >= DEM_JAM_DONE) {
        snprintf(why, size, "phase %u is not a jam in progress", (unsigned)jam->phase);
        rc = -1;
    } else if ((rc = dem_system_restore(&jam->s, jam->p.skin, &c.hs)) != DEM_OK) {
        snprintf(why, size, "%s", jam->s.errmsg);
    } else if (z.has_before &&
               (rc = dem_system_restore(&jam->before, jam->p.skin, &c.hb)) != DEM_OK) {
        snprintf(why, size, "%s", jam->before.errmsg);
    }
    jam_scratch_release(&c);
    jam->s.n_threads = jam->before.n_threads = jam->p.threads;
    return rc ? -1 : 0;
}

int dem_ckpt_jam_resume(struct dem_job *j, struct dem_jam *jam, const struct dem_jam_params *p)
{
    char path[PATH_MAX], why[PATH_MAX + 256], aside[PATH_MAX + 16];
    memset(jam, 0, sizeof *jam);
    jam->p = *p;
    int rc = jam_path(j, path);
    if (rc)
        return rc;
    if (access(path, F_OK) != 0)
        return 0;
    if (verify_file(path, why, sizeof why) == 0 && jam_load(j, jam, path, why, sizeof why) == 0) {
        dem_jobdir_note(j, "resuming the jam from '%s' (DEM step %llu, phi %.6f)", path,
                        (unsigned long long)jam->r.n_dem_steps, jam->phi);
        return 1;
    }
    dem_jam_release(jam);
    memset(jam, 0, sizeof *jam);
    jam->p = *p;
    snprintf(aside, sizeof aside, "%s.damaged", path);
    const int moved = rename(path, aside) == 0;
    dem_jobdir_note(j, "jamming checkpoint '%s' is not usable (%s)%s; jamming from the start", path,
                    why, moved ? ", set aside as .damaged" : "");
    return 0;
}

void dem_ckpt_jam_remove(struct dem_job *j)
{
    char path[PATH_MAX];
    if (!jam_path(j, path))
        unlink(path);
}
