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
#include "run.h"

#define CKPT_FORMAT "demq-checkpoint"
#define CKPT_VERSION 1
#define CKPT_USERBLOCK 512
#define CKPT_MAGIC "demq-checkpoint user block\n"
#define CKPT_KEEP 2

enum kind { K_F64, K_U64, K_I64, K_I32, K_U32, K_U8 };

struct field {
    const char *name;
    enum kind kind;
    void *data;
    size_t count;
};

static size_t kind_size(enum kind k)
{
    return k == K_U8 ? 1 : (k == K_I32 || k == K_U32) ? 4 : 8;
}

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

#define FRAME_F64 11

static void frames_to_columns(const struct dem_frame *f, size_t m, uint64_t *fu, double *ff)
{
    for (size_t k = 0; k < m; k++) {
        fu[2 * k] = f[k].step;
        fu[2 * k + 1] = f[k].cycle;
        const double v[FRAME_F64] = {
            f[k].time,     f[k].gamma,         f[k].L,        f[k].H, f[k].phi,
            f[k].pressure, f[k].pressure_mean, f[k].sigma_xy, f[k].z, f[k].rattler_fraction,
            f[k].dx2};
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
                                  .dx2 = v[10]};
    }
}

/* The field table: every piece of state, in one place. */
static size_t table(struct run *r, struct scratch *c, const struct sizes *z, struct field *f)
{
    struct dem_system *s = &r->s;
    struct dem_shear *sh = &r->sh;
    const size_t n = z->n, nb = z->n_boundary, nc = z->n_contacts;
    const size_t sp = z->strobe_pending, hp = z->hires_pending;
    size_t k = 0;
#define F(nm, kd, ptr, cnt) f[k++] = (struct field){nm, kd, (void *)(ptr), (cnt)}
    /* the system */
    F("step", K_U64, &s->step, 1);
    F("box", K_F64, &s->box, 4);
    F("law", K_F64, &s->law, 6);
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
    F("shear_params", K_F64, &sh->p, 5);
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
    return k;
}
#define MAX_FIELDS 80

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

static void ckpt_dir(const struct run *r, char *out, size_t size)
{
    snprintf(out, size, "%s/checkpoints", r->dir);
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

#define MAX_LISTED 64
typedef char ckpt_name[64];

/* The checkpoints in dir (ckpt-*.h5: not the .tmp of a write in progress, not the .damaged
 * set aside), newest (highest step) first; how many. */
static size_t list_checkpoints(const char *dir, ckpt_name *names)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    size_t m = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *nm = e->d_name;
        const size_t len = strlen(nm);
        if (strncmp(nm, "ckpt-", 5) == 0 && len > 8 && strcmp(nm + len - 3, ".h5") == 0 &&
            len < sizeof names[0] && m < MAX_LISTED)
            snprintf(names[m++], sizeof names[0], "%.63s", nm);
    }
    closedir(d);
    for (size_t i = 1; i < m; i++)
        for (size_t j = i; j > 0 && strcmp(names[j - 1], names[j]) < 0; j--) {
            ckpt_name t;
            memcpy(t, names[j], sizeof t);
            memcpy(names[j], names[j - 1], sizeof t);
            memcpy(names[j - 1], t, sizeof t);
        }
    return m;
}

/* Keeps the newest CKPT_KEEP checkpoints. */
static void prune(const char *dir)
{
    ckpt_name names[MAX_LISTED];
    const size_t m = list_checkpoints(dir, names);
    char path[4400];
    for (size_t i = CKPT_KEEP; i < m; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        unlink(path);
    }
}

/* The user block of a finished image: magic, size and CRC-32 of the bytes after the block. */
static void fill_userblock(unsigned char *image, size_t size, void *ctx)
{
    (void)ctx;
    uLong crc = crc32(0L, Z_NULL, 0);
    if (size > CKPT_USERBLOCK)
        crc = crc32_z(crc, image + CKPT_USERBLOCK, size - CKPT_USERBLOCK);
    char ub[CKPT_USERBLOCK];
    memset(ub, 0, sizeof ub);
    snprintf(ub, sizeof ub, "%ssize %llu\ncrc32 %08lx\n", CKPT_MAGIC, (unsigned long long)size,
             (unsigned long)crc);
    memcpy(image, ub, sizeof ub);
}

int ckpt_write(struct run *r)
{
    char dir[2300], path[2400], tmp[2500], msg[512];
    ckpt_dir(r, dir, sizeof dir);
    if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "demq-engine run: cannot make '%s': %s\n", dir, strerror(errno));
        return -1;
    }
    snprintf(path, sizeof path, "%s/ckpt-%012llu.h5", dir, (unsigned long long)r->s.step);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);

    struct scratch c;
    memset(&c, 0, sizeof c);
    struct sizes z = {.n = r->s.n,
                      .n_boundary = r->sh.n_boundary,
                      .strobe_pending = r->strobe.n_pending,
                      .hires_pending = r->hires_open ? r->hires.n_pending : 0};
    int rc = dem_history_collect(&r->s, &c.hist);
    z.n_contacts = c.hist.n;
    if (rc || scratch_alloc(&c, &z)) {
        scratch_release(&c);
        fprintf(stderr, "demq-engine run: out of memory for a checkpoint\n");
        return -1;
    }
    c.hires_next = r->hires_next;
    c.hires_open = (uint64_t)r->hires_open;
    c.hires_stride = r->hires_stride;
    c.strobe_committed = r->strobe.n_committed;
    frames_to_columns(r->strobe.frames, z.strobe_pending, c.strobe_fu, c.strobe_ff);
    memcpy(c.strobe_pos, r->strobe.pos, 2 * z.n * z.strobe_pending * sizeof(double));
    if (z.hires_pending) {
        frames_to_columns(r->hires.frames, z.hires_pending, c.hires_fu, c.hires_ff);
        memcpy(c.hires_pos, r->hires.pos, 2 * z.n * z.hires_pending * sizeof(double));
    }
    struct field f[MAX_FIELDS];
    const size_t nf = table(r, &c, &z, f);

    struct dem_h5 h;
    size_t bytes = 1u << 18; /* the state plus room for HDF5's metadata */
    for (size_t k = 0; k < nf; k++)
        bytes += f[k].count * kind_size(f[k].kind);
    rc = dem_h5_create_userblock(&h, tmp, CKPT_USERBLOCK, bytes, msg, sizeof msg);
    h.fill = fill_userblock; /* the image gets its size and checksum before it is written */
    if (!rc) {
        char *pj =
            json_dumps(r->params_json, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
        dem_h5_attr_string(&h, "/", "format", CKPT_FORMAT);
        dem_h5_attr_u64(&h, "/", "format_version", CKPT_VERSION);
        dem_h5_attr_string(&h, "/", "engine_version", DEM_VERSION);
        dem_h5_attr_string(&h, "/", "params", pj ? pj : "{}");
        free(pj);
        dem_h5_attr_u64(&h, "/", "n", z.n);
        dem_h5_attr_u64(&h, "/", "n_boundary", z.n_boundary);
        dem_h5_attr_u64(&h, "/", "n_contacts", z.n_contacts);
        dem_h5_attr_u64(&h, "/", "strobe_pending", z.strobe_pending);
        dem_h5_attr_u64(&h, "/", "hires_pending", z.hires_pending);
        dem_h5_attr_u64(&h, "/", "state_crc32", (uint64_t)table_crc(f, nf));
        dem_h5_group(&h, "/state");
        for (size_t k = 0; k < nf; k++) {
            char name[128];
            snprintf(name, sizeof name, "/state/%s", f[k].name);
            dem_h5_write(&h, name, kind_type(f[k].kind), f[k].count, 0, f[k].data);
        }
        rc = dem_h5_close(&h);
    }
    scratch_release(&c);
    if (!rc && dem_file_commit_path(tmp, path, msg, sizeof msg) != DEM_OK)
        rc = -1;
    if (rc) {
        unlink(tmp);
        fprintf(stderr,
                "demq-engine run: checkpoint at step %llu not written: %s; the "
                "previous checkpoint is intact\n",
                (unsigned long long)r->s.step, msg);
        return -1;
    }
    r->n_checkpoints++;
    struct stat st;
    if (stat(path, &st) == 0)
        r->checkpoint_bytes = (uint64_t)st.st_size;
    prune(dir);
    return 0;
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

/* Loads one verified checkpoint into r (system, cell, pending output). */
static int load(struct run *r, const char *path, char *why, size_t size)
{
    struct dem_h5 h;
    char msg[512];
    if (dem_h5_open(&h, path, msg, sizeof msg)) {
        snprintf(why, size, "%s", msg);
        return -1;
    }
    char format[64] = "";
    uint64_t version = 0, crc_want = 0;
    struct sizes z;
    dem_h5_get_string(&h, "/", "format", format, sizeof format);
    dem_h5_get_u64(&h, "/", "format_version", &version);
    dem_h5_get_u64(&h, "/", "n", &z.n);
    dem_h5_get_u64(&h, "/", "n_boundary", &z.n_boundary);
    dem_h5_get_u64(&h, "/", "n_contacts", &z.n_contacts);
    dem_h5_get_u64(&h, "/", "strobe_pending", &z.strobe_pending);
    dem_h5_get_u64(&h, "/", "hires_pending", &z.hires_pending);
    dem_h5_get_u64(&h, "/", "state_crc32", &crc_want);
    /* the job's parameters as the checkpoint recorded them must be this job's */
    char *pj = json_dumps(r->params_json, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    char *stored = malloc(1 << 16);
    const int same_job = pj && stored && !dem_h5_get_string(&h, "/", "params", stored, 1 << 16) &&
                         strcmp(pj, stored) == 0;
    free(pj);
    free(stored);
    if (h.failed || strcmp(format, CKPT_FORMAT) != 0 || version != CKPT_VERSION ||
        z.n != r->o->p.n || z.n_boundary > z.n || !same_job) {
        snprintf(why, size, "%s",
                 h.failed ? msg
                          : "not a checkpoint of this job's parameters, format or engine version");
        dem_h5_close(&h);
        return -1;
    }
    struct scratch c;
    memset(&c, 0, sizeof c);
    struct dem_shear *sh = &r->sh;
    memset(sh, 0, sizeof *sh);
    int rc = dem_system_init(&r->s, (size_t)z.n);
    sh->n_boundary = (size_t)z.n_boundary;
    sh->boundary = malloc((z.n_boundary + 1) * sizeof *sh->boundary);
    sh->bx0 = malloc((z.n_boundary + 1) * sizeof *sh->bx0);
    sh->bY = malloc((z.n_boundary + 1) * sizeof *sh->bY);
    r->prev_x = malloc((z.n + 1) * sizeof *r->prev_x);
    c.hist.n = (size_t)z.n_contacts;
    c.hist.pair = malloc((2 * z.n_contacts + 1) * sizeof *c.hist.pair);
    c.hist.spring = malloc((2 * z.n_contacts + 1) * sizeof *c.hist.spring);
    if (rc || !sh->boundary || !sh->bx0 || !sh->bY || !r->prev_x || !c.hist.pair ||
        !c.hist.spring || scratch_alloc(&c, &z)) {
        snprintf(why, size, "out of memory");
        dem_h5_close(&h);
        scratch_release(&c);
        return -1;
    }
    struct field f[MAX_FIELDS];
    const size_t nf = table(r, &c, &z, f);
    for (size_t k = 0; k < nf && !h.failed; k++) {
        char name[128];
        snprintf(name, sizeof name, "/state/%s", f[k].name);
        dem_h5_read(&h, name, kind_type(f[k].kind), f[k].count, 0, f[k].data);
    }
    rc = dem_h5_close(&h);
    if (rc) {
        snprintf(why, size, "%s", msg);
    } else if ((uint64_t)table_crc(f, nf) != crc_want) {
        snprintf(why, size, "the state read back does not match its checksum");
        rc = -1;
    } else if ((rc = dem_system_restore(&r->s, r->o->p.skin, &c.hist)) != DEM_OK) {
        snprintf(why, size, "%s", r->s.errmsg);
    } else if ((rc = run_open_traj(r)) == 0) {
        r->hires_next = (size_t)c.hires_next;
        r->hires_stride = c.hires_stride;
        r->strobe.n_committed = c.strobe_committed;
        rc = set_pending(&r->strobe, c.strobe_pos, c.strobe_fu, c.strobe_ff, z.strobe_pending);
        if (!rc && c.hires_open) {
            rc = run_open_hires(r);
            if (!rc)
                rc = set_pending(&r->hires, c.hires_pos, c.hires_fu, c.hires_ff, z.hires_pending);
        }
        if (rc)
            snprintf(why, size, "cannot restore the pending trajectory frames");
    } else {
        snprintf(why, size, "cannot open the trajectory");
    }
    scratch_release(&c);
    return rc ? -1 : 0;
}

static void unload(struct run *r)
{
    if (r->s.n)
        dem_system_release(&r->s);
    memset(&r->s, 0, sizeof r->s);
    dem_shear_release(&r->sh);
    free(r->prev_x);
    r->prev_x = NULL;
    dem_traj_release(&r->strobe);
    if (r->hires_open)
        dem_traj_release(&r->hires);
    r->hires_open = 0;
}

int ckpt_resume(struct run *r)
{
    char dir[2300], path[2400], why[600];
    ckpt_dir(r, dir, sizeof dir);
    ckpt_name names[MAX_LISTED];
    const size_t m = list_checkpoints(dir, names);
    for (size_t i = 0; i < m; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        if (verify_file(path, why, sizeof why) == 0 && load(r, path, why, sizeof why) == 0) {
            fprintf(stderr, "demq-engine run: resuming from '%s' (cycle %llu, step %llu)\n", path,
                    (unsigned long long)r->sh.cycle, (unsigned long long)r->s.step);
            return 1;
        }
        unload(r);
        /* set aside (kept for inspection, no longer counted among the newest two) */
        char aside[2500];
        snprintf(aside, sizeof aside, "%s.damaged", path);
        const int moved = rename(path, aside) == 0;
        fprintf(stderr, "demq-engine run: checkpoint '%s' is not usable (%s)%s%s\n", path, why,
                moved ? ", set aside as .damaged" : "",
                i + 1 < m ? "; trying the previous one" : "");
    }
    if (m)
        fprintf(stderr, "demq-engine run: no valid checkpoint in '%s': starting over\n", dir);
    return 0;
}
