/* packing.c - packing files: HDF5 with the particles, the box, the contact history and every
 * parameter used to make them (schema/packing.md). What `demq-engine jam` writes and
 * `integrate` and the shear protocol read. Not a checkpoint: forces are recomputed on load.
 * A packing is input from anyone: the reader checks the particle count against the contract's
 * limit and every dataset's shape, type and data in the file against it before it allocates
 * anything, then the positions (dem_system_check_positions); the writer never writes a state
 * that is not finite. */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "contract.h"
#include "dem_h5.h"
#include "dem_io.h"

#define PACKING_FORMAT "demq-packing"
#define PACKING_VERSION 1
/* A disk touches at most 7 or 8 others, so a packing has fewer than 4 n touching pairs: a
 * list of more than 8 n is not a packing's (and is not allocated) */
#define PACKING_PAIRS_PER_DISK 8

static void write_law(struct dem_h5 *h, const struct dem_law *law)
{
    dem_h5_attr_double(h, "/", "kn", law->kn);
    dem_h5_attr_double(h, "/", "kt", law->kt);
    dem_h5_attr_double(h, "/", "gamma_n", law->gamma_n);
    dem_h5_attr_double(h, "/", "gamma_t", law->gamma_t);
    dem_h5_attr_double(h, "/", "mu", law->mu);
    dem_h5_attr_double(h, "/", "dt", law->dt);
}

static void write_jam(struct dem_h5 *h, const struct dem_jam_params *p,
                      const struct dem_jam_result *r)
{
    dem_h5_attr_string(h, "/", "protocol", "jam");
    dem_h5_attr_u64(h, "/", "seed", p->seed);
    dem_h5_attr_double(h, "/", "target_pressure", p->pressure);
    dem_h5_attr_double(h, "/", "pressure_tol", p->pressure_tol);
    dem_h5_attr_double(h, "/", "dphi", p->dphi);
    dem_h5_attr_double(h, "/", "phi_fine", p->phi_fine);
    dem_h5_attr_double(h, "/", "dphi_coarse", p->dphi_coarse);
    dem_h5_attr_double(h, "/", "pressure_zero", p->pressure_zero);
    dem_h5_attr_double(h, "/", "phi_start", p->phi_start);
    dem_h5_attr_string(h, "/", "relaxation", p->relaxation == DEM_JAM_VISCOUS ? "viscous" : "fire");
    dem_h5_attr_double(h, "/", "damping", p->damping);
    dem_h5_attr_double(h, "/", "fire_dt_max", p->fire_dt_max);
    dem_h5_attr_double(h, "/", "fire_alpha_start", p->fire_alpha_start);
    dem_h5_attr_double(h, "/", "force_tol", p->force_tol);
    dem_h5_attr_double(h, "/", "final_force_tol", p->final_force_tol);
    dem_h5_attr_double(h, "/", "ke_tol", p->ke_tol);
    dem_h5_attr_u64(h, "/", "max_relax_steps", p->max_relax_steps);
    dem_h5_attr_double(h, "/", "phi_max", p->phi_max);
    dem_h5_attr_double(h, "/", "skin", p->skin);
    dem_h5_attr_u64(h, "/", "n_compressions", r->n_compressions);
    dem_h5_attr_u64(h, "/", "n_jumps", r->n_jumps);
    dem_h5_attr_u64(h, "/", "n_relaxations", r->n_relaxations);
    dem_h5_attr_u64(h, "/", "n_dem_steps", r->n_dem_steps);
    dem_h5_attr_u64(h, "/", "n_bisections", r->n_bisections);
}

/* Observables of the state as written, one implementation (observe.c) for every file. */
static int write_observables(struct dem_h5 *h, struct dem_system *s, double mu)
{
    struct dem_coordination c;
    int rc = dem_observe_coordination(s, dem_observe_rattler_min_contacts(mu), &c);
    if (rc)
        return rc;
    double sigma[4];
    dem_observe_stress(s, sigma);
    dem_h5_attr_double(h, "/", "phi", dem_observe_packing_fraction(s));
    dem_h5_attr_double(h, "/", "pressure", dem_observe_pressure(s));
    dem_h5_attr_doubles(h, "/", "sigma", sigma, 4);
    dem_h5_attr_double(h, "/", "z", c.z);
    dem_h5_attr_double(h, "/", "rattler_fraction", c.rattler_fraction);
    dem_h5_attr_u64(h, "/", "n_contacts", c.n_contacts);
    return DEM_OK;
}

/* Interleaves two SoA arrays into rows of two. */
static void *pack2(const void *a, const void *b, size_t n, size_t size)
{
    unsigned char *out = malloc(2 * n * size + 1);
    if (!out)
        return NULL;
    for (size_t i = 0; i < n; i++) {
        memcpy(out + (2 * i) * size, (const unsigned char *)a + i * size, size);
        memcpy(out + (2 * i + 1) * size, (const unsigned char *)b + i * size, size);
    }
    return out;
}

static void unpack2(const void *in, void *a, void *b, size_t n, size_t size)
{
    for (size_t i = 0; i < n; i++) {
        memcpy((unsigned char *)a + i * size, (const unsigned char *)in + (2 * i) * size, size);
        memcpy((unsigned char *)b + i * size, (const unsigned char *)in + (2 * i + 1) * size, size);
    }
}

static int write_particles(struct dem_h5 *h, const struct dem_system *s)
{
    const size_t n = s->n;
    double box[4] = {s->box.xlo, s->box.ylo, s->box.lx, s->box.ly};
    dem_h5_write(h, "/box", H5T_NATIVE_DOUBLE, 4, 0, box);
    dem_h5_group(h, "/particles");
    dem_h5_write(h, "/particles/id", H5T_NATIVE_INT64, n, 0, s->id);
    dem_h5_write(h, "/particles/type", H5T_NATIVE_INT32, n, 0, s->type);
    dem_h5_write(h, "/particles/radius", H5T_NATIVE_DOUBLE, n, 0, s->r);
    dem_h5_write(h, "/particles/omega", H5T_NATIVE_DOUBLE, n, 0, s->w);
    void *pos = pack2(s->x, s->y, n, sizeof(double));
    void *vel = pack2(s->vx, s->vy, n, sizeof(double));
    void *img = pack2(s->ix, s->iy, n, sizeof(int32_t));
    int rc = pos && vel && img ? DEM_OK : DEM_ENOMEM;
    if (!rc) {
        dem_h5_write(h, "/particles/position", H5T_NATIVE_DOUBLE, n, 2, pos);
        dem_h5_write(h, "/particles/velocity", H5T_NATIVE_DOUBLE, n, 2, vel);
        dem_h5_write(h, "/particles/image", H5T_NATIVE_INT32, n, 2, img);
    }
    free(pos);
    free(vel);
    free(img);
    return rc;
}

static int write_contacts(struct dem_h5 *h, const struct dem_system *s)
{
    struct dem_history hist;
    int rc = dem_history_collect(s, &hist);
    if (rc)
        return rc;
    dem_h5_group(h, "/contacts");
    dem_h5_write(h, "/contacts/pair", H5T_NATIVE_UINT32, hist.n, 2, hist.pair);
    dem_h5_write(h, "/contacts/spring", H5T_NATIVE_DOUBLE, hist.n, 2, hist.spring);
    dem_history_release(&hist);
    return DEM_OK;
}

int dem_packing_write(struct dem_system *s, const char *path, const struct dem_packing_info *info)
{
    char tmp[PATH_MAX];
    const int kind = dem_file_begin_state_write(s, path, tmp, sizeof tmp);
    if (kind < 0)
        return kind;
    /* a device or a FIFO is written in place, never replaced by a file */
    const int is_stream = kind == DEM_FILE_STREAM;
    struct dem_h5 h;
    int rc = dem_h5_create(&h, is_stream ? path : tmp, s->errmsg, sizeof s->errmsg);
    if (rc)
        return rc;
    h.is_stream = is_stream;
    dem_h5_attr_string(&h, "/", "format", PACKING_FORMAT);
    dem_h5_attr_u64(&h, "/", "format_version", PACKING_VERSION);
    dem_h5_attr_string(&h, "/", "engine_version", DEM_VERSION);
    dem_h5_attr_u64(&h, "/", "n", s->n);
    dem_h5_attr_u64(&h, "/", "step", s->step);
    write_law(&h, &info->law);
    if (info->has_jam)
        write_jam(&h, &info->jam, &info->result);
    else
        dem_h5_attr_string(&h, "/", "protocol", "none");
    rc = write_observables(&h, s, info->law.mu);
    if (!rc)
        rc = write_particles(&h, s);
    if (!rc)
        rc = write_contacts(&h, s);
    int rc_close = dem_h5_close(&h);
    rc = rc ? rc : rc_close;
    if (rc) {
        if (!is_stream)
            remove(tmp);
        return rc;
    }
    return is_stream ? DEM_OK : dem_file_commit_path(tmp, path, s->errmsg, sizeof s->errmsg);
}

static void read_info(struct dem_h5 *h, struct dem_packing_info *info)
{
    memset(info, 0, sizeof *info);
    struct dem_law *law = &info->law;
    dem_h5_get_double(h, "/", "kn", &law->kn);
    dem_h5_get_double(h, "/", "kt", &law->kt);
    dem_h5_get_double(h, "/", "gamma_n", &law->gamma_n);
    dem_h5_get_double(h, "/", "gamma_t", &law->gamma_t);
    dem_h5_get_double(h, "/", "mu", &law->mu);
    dem_h5_get_double(h, "/", "dt", &law->dt);
    char protocol[32] = "";
    dem_h5_get_string(h, "/", "protocol", protocol, sizeof protocol);
    if (strcmp(protocol, "jam") != 0)
        return;
    struct dem_jam_params *p = &info->jam;
    struct dem_jam_result *r = &info->result;
    info->has_jam = 1;
    dem_jam_defaults(p);
    p->mu = law->mu;
    dem_h5_get_u64(h, "/", "seed", &p->seed);
    dem_h5_get_double(h, "/", "target_pressure", &p->pressure);
    dem_h5_get_double(h, "/", "pressure_tol", &p->pressure_tol);
    dem_h5_get_double(h, "/", "dphi", &p->dphi);
    dem_h5_get_double(h, "/", "phi_fine", &p->phi_fine);
    dem_h5_get_double(h, "/", "dphi_coarse", &p->dphi_coarse);
    dem_h5_get_double(h, "/", "pressure_zero", &p->pressure_zero);
    dem_h5_get_double(h, "/", "phi_start", &p->phi_start);
    char relaxation[16] = "viscous"; /* files of engine 0.1-0.2 have no such attribute */
    if (dem_h5_has_attr(h, "/", "relaxation"))
        dem_h5_get_string(h, "/", "relaxation", relaxation, sizeof relaxation);
    p->relaxation = strcmp(relaxation, "fire") ? DEM_JAM_VISCOUS : DEM_JAM_FIRE;
    dem_h5_get_double(h, "/", "damping", &p->damping);
    if (p->relaxation == DEM_JAM_FIRE) {
        dem_h5_get_double(h, "/", "fire_dt_max", &p->fire_dt_max);
        p->fire_alpha_start = 0.1; /* engine 0.3.0's constant, for files without the attribute */
        if (dem_h5_has_attr(h, "/", "fire_alpha_start"))
            dem_h5_get_double(h, "/", "fire_alpha_start", &p->fire_alpha_start);
    }
    dem_h5_get_double(h, "/", "force_tol", &p->force_tol);
    dem_h5_get_double(h, "/", "final_force_tol", &p->final_force_tol);
    dem_h5_get_double(h, "/", "ke_tol", &p->ke_tol);
    dem_h5_get_u64(h, "/", "max_relax_steps", &p->max_relax_steps);
    dem_h5_get_double(h, "/", "phi_max", &p->phi_max);
    dem_h5_get_double(h, "/", "skin", &p->skin);
    dem_h5_get_u64(h, "/", "n_compressions", &r->n_compressions);
    dem_h5_get_u64(h, "/", "n_jumps", &r->n_jumps);
    dem_h5_get_u64(h, "/", "n_relaxations", &r->n_relaxations);
    dem_h5_get_u64(h, "/", "n_dem_steps", &r->n_dem_steps);
    dem_h5_get_u64(h, "/", "n_bisections", &r->n_bisections);
    dem_h5_get_double(h, "/", "phi", &r->phi);
    dem_h5_get_double(h, "/", "pressure", &r->pressure);
    dem_h5_get_doubles(h, "/", "sigma", r->sigma, 4);
    dem_h5_get_double(h, "/", "z", &r->coord.z);
    dem_h5_get_double(h, "/", "rattler_fraction", &r->coord.rattler_fraction);
    uint64_t nc = 0;
    dem_h5_get_u64(h, "/", "n_contacts", &nc);
    r->coord.n_contacts = nc;
    p->n = 0; /* set by the caller from the particle count */
}

/* Before anything is allocated: every dataset is there with n rows (the contacts: *m, at
 * most PACKING_PAIRS_PER_DISK n) of numbers of the expected kind, and its data is in the file:
 * a 40 kB file that says it holds 10^9 disks (datasets declared but never written read as
 * their fill value) is refused here, not allocated and read for minutes. */
static int check_shapes(struct dem_h5 *h, size_t n, size_t *m)
{
    static const struct {
        const char *name;
        H5T_class_t cls;
        size_t cols;
    } per_disk[] = {{"/particles/id", H5T_INTEGER, 0},     {"/particles/type", H5T_INTEGER, 0},
                    {"/particles/radius", H5T_FLOAT, 0},   {"/particles/omega", H5T_FLOAT, 0},
                    {"/particles/position", H5T_FLOAT, 2}, {"/particles/velocity", H5T_FLOAT, 2},
                    {"/particles/image", H5T_INTEGER, 2}};
    int rc = dem_h5_check_dataset(h, "/box", H5T_FLOAT, 4, 0);
    for (size_t k = 0; !rc && k < sizeof per_disk / sizeof per_disk[0]; k++)
        rc = dem_h5_check_dataset(h, per_disk[k].name, per_disk[k].cls, n, per_disk[k].cols);
    if (!rc)
        rc = dem_h5_rows(h, "/contacts/pair", m);
    if (!rc && *m > PACKING_PAIRS_PER_DISK * n) {
        snprintf(h->errmsg, h->errmsg_size,
                 "'%.300s': %zu contacts for %zu disks (more than %d per disk: not a packing)",
                 h->path, *m, n, PACKING_PAIRS_PER_DISK);
        h->failed = 1;
        return DEM_EFORMAT;
    }
    if (!rc)
        rc = dem_h5_check_dataset(h, "/contacts/pair", H5T_INTEGER, *m, 2);
    if (!rc)
        rc = dem_h5_check_dataset(h, "/contacts/spring", H5T_FLOAT, *m, 2);
    return rc;
}

static int read_particles(struct dem_h5 *h, struct dem_system *s)
{
    const size_t n = s->n;
    double box[4];
    int rc = dem_h5_read(h, "/box", H5T_NATIVE_DOUBLE, 4, 0, box);
    s->box = (struct dem_box){box[0], box[1], box[2], box[3]};
    if (!rc)
        rc = dem_h5_read(h, "/particles/id", H5T_NATIVE_INT64, n, 0, s->id);
    if (!rc)
        rc = dem_h5_read(h, "/particles/type", H5T_NATIVE_INT32, n, 0, s->type);
    if (!rc)
        rc = dem_h5_read(h, "/particles/radius", H5T_NATIVE_DOUBLE, n, 0, s->r);
    if (!rc)
        rc = dem_h5_read(h, "/particles/omega", H5T_NATIVE_DOUBLE, n, 0, s->w);
    if (rc)
        return rc;
    double *pos = malloc(2 * n * sizeof *pos), *vel = malloc(2 * n * sizeof *vel);
    int32_t *img = malloc(2 * n * sizeof *img);
    rc = pos && vel && img ? DEM_OK : DEM_ENOMEM;
    if (!rc)
        rc = dem_h5_read(h, "/particles/position", H5T_NATIVE_DOUBLE, n, 2, pos);
    if (!rc)
        rc = dem_h5_read(h, "/particles/velocity", H5T_NATIVE_DOUBLE, n, 2, vel);
    if (!rc)
        rc = dem_h5_read(h, "/particles/image", H5T_NATIVE_INT32, n, 2, img);
    if (!rc) {
        unpack2(pos, s->x, s->y, n, sizeof(double));
        unpack2(vel, s->vx, s->vy, n, sizeof(double));
        unpack2(img, s->ix, s->iy, n, sizeof(int32_t));
    }
    free(pos);
    free(vel);
    free(img);
    return rc;
}

static int read_contacts(struct dem_h5 *h, struct dem_history *hist, size_t m)
{
    memset(hist, 0, sizeof *hist);
    hist->pair = malloc((2 * m + 1) * sizeof *hist->pair);
    hist->spring = malloc((2 * m + 1) * sizeof *hist->spring);
    if (!hist->pair || !hist->spring)
        return DEM_ENOMEM;
    hist->n = m;
    int rc = dem_h5_read(h, "/contacts/pair", H5T_NATIVE_UINT32, m, 2, hist->pair);
    return rc ? rc : dem_h5_read(h, "/contacts/spring", H5T_NATIVE_DOUBLE, m, 2, hist->spring);
}

int dem_packing_read(struct dem_system *s, const char *path, struct dem_history *hist,
                     struct dem_packing_info *info)
{
    char msg[sizeof s->errmsg] = "";
    struct dem_packing_info local;
    memset(s, 0, sizeof *s);
    memset(hist, 0, sizeof *hist);
    struct dem_h5 h;
    int rc = dem_h5_open(&h, path, msg, sizeof msg);
    if (rc) {
        snprintf(s->errmsg, sizeof s->errmsg, "%s", msg);
        return rc;
    }
    char format[64] = "";
    uint64_t version = 0, n = 0;
    size_t m = 0;
    dem_h5_get_string(&h, "/", "format", format, sizeof format);
    dem_h5_get_u64(&h, "/", "format_version", &version);
    dem_h5_get_u64(&h, "/", "n", &n);
    if (!h.failed && (strcmp(format, PACKING_FORMAT) != 0 || version != PACKING_VERSION))
        rc = DEM_EFORMAT, snprintf(msg, sizeof msg, "'%.300s': not a %s file of version %d", path,
                                   PACKING_FORMAT, PACKING_VERSION);
    if (!rc && !h.failed && (n < 1 || n > DEMQ_N_MAX))
        rc = DEM_EFORMAT,
        snprintf(msg, sizeof msg, "'%.300s': n = %llu disks (a packing holds 1 to %d)", path,
                 (unsigned long long)n, DEMQ_N_MAX);
    if (!rc && !h.failed)
        rc = check_shapes(&h, (size_t)n, &m);
    if (!rc && !h.failed && (rc = dem_system_init(s, (size_t)n)) != DEM_OK)
        snprintf(msg, sizeof msg, "'%.200s': %.300s", path, s->errmsg);
    if (!rc) {
        read_info(&h, info ? info : &local);
        rc = read_particles(&h, s);
    }
    if (!rc)
        rc = read_contacts(&h, hist, m);
    int rc_close = dem_h5_close(&h);
    if (!rc)
        rc = rc_close;
    if (!rc && (rc = dem_system_check_positions(s)) != DEM_OK)
        snprintf(msg, sizeof msg, "'%.200s': %.300s", path, s->errmsg);
    if (info && !rc && info->has_jam)
        info->jam.n = s->n;
    if (rc) {
        dem_system_release(s);
        dem_history_release(hist);
        if (msg[0])
            snprintf(s->errmsg, sizeof s->errmsg, "%s", msg);
        else
            snprintf(s->errmsg, sizeof s->errmsg, "'%.300s': %s", path,
                     rc == DEM_ENOMEM ? "out of memory" : "cannot read the packing");
        return rc == DEM_ENOMEM ? rc : DEM_EFORMAT;
    }
    return DEM_OK;
}

int dem_packing_load(struct dem_system *s, const char *path, struct dem_history *h)
{
    memset(h, 0, sizeof *h);
    memset(s, 0, sizeof *s);
    /* a regular file with data, opened without blocking (a FIFO is refused, not waited on) */
    int rc = dem_file_check_input(path, s->errmsg, sizeof s->errmsg);
    if (rc)
        return rc;
    const int is_h5 = dem_file_is_hdf5(path);
    if (is_h5 < 0) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot open '%.400s': %s", path, strerror(errno));
        return DEM_EIO;
    }
    return is_h5 ? dem_packing_read(s, path, h, NULL) : dem_lammps_read(s, path);
}
