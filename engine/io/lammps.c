/* lammps.c - LAMMPS data files, atom_style sphere, in 2D: the header (atoms, atom types,
 * box bounds), the Atoms section (id type diameter density x y z [ix iy iz]) and the optional
 * Velocities section (id vx vy vz wx wy wz). No library reads this format, hence a parser
 * here; it is strict: every malformed line is an error naming the file and the line.
 * It does not support triclinic boxes, molecular sections or 3D data. The count of atoms is
 * checked against the contract's limit and the file's size before anything is allocated, and
 * the positions (dem_system_check_positions) once read.
 */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "contract.h"
#include "dem_io.h"

/* the shortest atom line: "1 1 1 1 0 0 0\n" */
#define ATOM_LINE_MIN_BYTES 14

struct reader {
    FILE *fp;
    long long size; /* of the file, in bytes */
    const char *path;
    char *line;
    size_t cap;
    long lineno;
    char *errmsg;
    size_t errmsg_size;
};

static int fail(struct reader *rd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static int fail(struct reader *rd, const char *fmt, ...)
{
    int len = snprintf(rd->errmsg, rd->errmsg_size, "%s:%ld: ", rd->path, rd->lineno);
    va_list ap;
    va_start(ap, fmt);
    if (len >= 0 && (size_t)len < rd->errmsg_size)
        vsnprintf(rd->errmsg + len, rd->errmsg_size - (size_t)len, fmt, ap);
    va_end(ap);
    return DEM_EFORMAT;
}

/* Next line with its comment removed and surrounding blanks trimmed; NULL at end of file. */
static char *next_line(struct reader *rd)
{
    if (getline(&rd->line, &rd->cap, rd->fp) < 0)
        return NULL;
    rd->lineno++;
    char *p = rd->line;
    char *hash = strchr(p, '#');
    if (hash)
        *hash = '\0';
    while (isspace((unsigned char)*p))
        p++;
    size_t n = strlen(p);
    while (n > 0 && isspace((unsigned char)p[n - 1]))
        p[--n] = '\0';
    return p;
}

/* Splits a line into at most max whitespace-separated fields; returns their number. */
static int split(char *p, char **field, int max)
{
    int n = 0;
    while (*p) {
        while (isspace((unsigned char)*p))
            p++;
        if (!*p)
            break;
        if (n == max)
            return max + 1;
        field[n++] = p;
        while (*p && !isspace((unsigned char)*p))
            p++;
        if (*p)
            *p++ = '\0';
    }
    return n;
}

static int parse_double(const char *t, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(t, &end);
    if (end == t || *end || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_int(const char *t, long long *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(t, &end, 10);
    if (end == t || *end || errno == ERANGE)
        return -1;
    *out = v;
    return 0;
}

struct header {
    long long n_atoms, n_types;
    double lo[3], hi[3];
    int has_box[3];
};

/* Parses one header line; returns 1 if it was one, 0 if it is not a header line. */
static int header_line(struct reader *rd, char *p, struct header *h, int *err)
{
    char *f[8];
    char copy[256];
    snprintf(copy, sizeof copy, "%s", p);
    int nf = split(copy, f, 7);
    if (nf < 2 || nf > 7)
        return 0;
    static const char *axes[3][2] = {{"xlo", "xhi"}, {"ylo", "yhi"}, {"zlo", "zhi"}};
    for (int a = 0; a < 3; a++)
        if (nf == 4 && !strcmp(f[2], axes[a][0]) && !strcmp(f[3], axes[a][1])) {
            if (parse_double(f[0], &h->lo[a]) || parse_double(f[1], &h->hi[a]) ||
                !(h->hi[a] > h->lo[a]))
                *err = fail(rd, "invalid box bounds '%s'", p);
            h->has_box[a] = 1;
            return 1;
        }
    if (nf == 6 && !strcmp(f[3], "xy"))
        return *err = fail(rd, "triclinic boxes are not supported"), 1;
    long long count;
    if (parse_int(f[0], &count))
        return 0;
    if (count < 0)
        return *err = fail(rd, "negative count '%s'", p), 1;
    if (nf == 2 && !strcmp(f[1], "atoms")) {
        h->n_atoms = count;
        return 1;
    }
    if (nf == 3 && !strcmp(f[1], "atom") && !strcmp(f[2], "types")) {
        h->n_types = count;
        return 1;
    }
    /* bonds, angles, ... are fine as long as there are none */
    if (count == 0)
        return 1;
    *err = fail(rd, "unsupported header line '%s' (only atoms and atom types)", p);
    return 1;
}

struct id_index {
    long long id;
    size_t index;
};

static int cmp_id(const void *a, const void *b)
{
    const struct id_index *x = a, *y = b;
    return (x->id > y->id) - (x->id < y->id);
}

static int read_atoms(struct reader *rd, struct dem_system *s, const struct header *h,
                      struct id_index *ids)
{
    for (size_t i = 0; i < s->n; i++) {
        char *p;
        do
            p = next_line(rd);
        while (p && !*p);
        if (!p)
            return fail(rd, "Atoms section ends after %zu of %zu atoms", i, s->n);
        char *f[11];
        int nf = split(p, f, 10);
        if (nf != 7 && nf != 10)
            return fail(rd,
                        "expected 'id type diameter density x y z [ix iy iz]', got %d "
                        "fields",
                        nf);
        long long id, type, img[3] = {0, 0, 0};
        double d, rho, pos[3];
        if (parse_int(f[0], &id) || id < 1)
            return fail(rd, "invalid atom id '%s'", f[0]);
        if (parse_int(f[1], &type) || type < 1 || type > h->n_types)
            return fail(rd, "invalid atom type '%s' (there are %lld types)", f[1], h->n_types);
        if (parse_double(f[2], &d) || !(d > 0.0))
            return fail(rd, "invalid diameter '%s' (must be positive)", f[2]);
        if (parse_double(f[3], &rho) || !(rho > 0.0))
            return fail(rd, "invalid density '%s' (must be positive)", f[3]);
        for (int a = 0; a < 3; a++)
            if (parse_double(f[4 + a], &pos[a]))
                return fail(rd, "invalid coordinate '%s'", f[4 + a]);
        if (pos[2] != 0.0)
            return fail(rd, "z = %s: this is a 2D engine, z must be 0", f[6]);
        for (int a = 0; nf == 10 && a < 3; a++)
            if (parse_int(f[7 + a], &img[a]) || img[a] < INT32_MIN / 2 || img[a] > INT32_MAX / 2)
                return fail(rd, "invalid image flag '%s'", f[7 + a]);
        s->id[i] = id;
        s->type[i] = (int32_t)type;
        s->r[i] = 0.5 * d;
        s->x[i] = pos[0];
        s->y[i] = pos[1];
        s->ix[i] = (int32_t)img[0];
        s->iy[i] = (int32_t)img[1];
        ids[i].id = id;
        ids[i].index = i;
    }
    return DEM_OK;
}

static int read_velocities(struct reader *rd, struct dem_system *s, const struct id_index *ids,
                           uint8_t *seen)
{
    for (size_t k = 0; k < s->n; k++) {
        char *p;
        do
            p = next_line(rd);
        while (p && !*p);
        if (!p)
            return fail(rd, "Velocities section ends after %zu of %zu atoms", k, s->n);
        char *f[8];
        if (split(p, f, 7) != 7)
            return fail(rd, "expected 'id vx vy vz wx wy wz'");
        long long id;
        double v[6];
        if (parse_int(f[0], &id))
            return fail(rd, "invalid atom id '%s'", f[0]);
        for (int a = 0; a < 6; a++)
            if (parse_double(f[1 + a], &v[a]))
                return fail(rd, "invalid velocity '%s'", f[1 + a]);
        if (v[2] != 0.0 || v[3] != 0.0 || v[4] != 0.0)
            return fail(rd, "vz, wx and wy must be 0 in 2D");
        struct id_index key = {id, 0};
        const struct id_index *hit = bsearch(&key, ids, s->n, sizeof *ids, cmp_id);
        if (!hit)
            return fail(rd, "velocity of atom %lld, which is not in the Atoms section", id);
        if (seen[hit->index])
            return fail(rd, "second velocity line for atom %lld", id);
        seen[hit->index] = 1;
        s->vx[hit->index] = v[0];
        s->vy[hit->index] = v[1];
        s->w[hit->index] = v[5];
    }
    return DEM_OK;
}

static int skip_lines(struct reader *rd, long long count, const char *section)
{
    for (long long k = 0; k < count; k++) {
        char *p;
        do
            p = next_line(rd);
        while (p && !*p);
        if (!p)
            return fail(rd, "%s section ends early", section);
    }
    return DEM_OK;
}

static int read_body(struct reader *rd, struct dem_system *s)
{
    struct header h = {0};
    int err = 0;
    char *p = next_line(rd); /* the first line is a title */
    if (!p)
        return fail(rd, "empty file");
    while ((p = next_line(rd)) && !err) {
        if (!*p)
            continue;
        if (!header_line(rd, p, &h, &err))
            break;
    }
    if (err)
        return err;
    if (!p)
        return fail(rd, "no Atoms section");
    if (h.n_atoms < 1 || !h.has_box[0] || !h.has_box[1] || h.n_types < 1)
        return fail(rd, "the header needs 'N atoms' (N >= 1), 'N atom types', xlo xhi, ylo yhi");
    if (h.has_box[2] && !(h.lo[2] <= 0.0 && h.hi[2] >= 0.0))
        return fail(rd, "zlo zhi must contain z = 0");
    if (h.n_atoms > DEMQ_N_MAX)
        return fail(rd, "%lld atoms: a data file holds at most %d", h.n_atoms, DEMQ_N_MAX);
    if (h.n_atoms > rd->size / ATOM_LINE_MIN_BYTES)
        return fail(rd, "%lld atoms cannot be in a file of %lld bytes (an atom line takes %d)",
                    h.n_atoms, rd->size, ATOM_LINE_MIN_BYTES);
    int rc = dem_system_init(s, (size_t)h.n_atoms);
    if (rc)
        return fail(rd, "cannot allocate %lld atoms", h.n_atoms);
    s->box = (struct dem_box){h.lo[0], h.lo[1], h.hi[0] - h.lo[0], h.hi[1] - h.lo[1]};
    struct id_index *ids = calloc(s->n, sizeof *ids);
    uint8_t *seen = calloc(s->n, 1);
    if (!ids || !seen) {
        rc = fail(rd, "cannot allocate %zu atoms", s->n);
        goto out;
    }
    int has_atoms = 0, has_vel = 0;
    for (; p; p = next_line(rd)) {
        if (!*p)
            continue;
        if (!strcmp(p, "Atoms") && !has_atoms) {
            rc = read_atoms(rd, s, &h, ids);
            if (rc)
                goto out;
            qsort(ids, s->n, sizeof *ids, cmp_id);
            for (size_t k = 1; k < s->n; k++)
                if (ids[k].id == ids[k - 1].id) {
                    rc = fail(rd, "atom id %lld appears twice", ids[k].id);
                    goto out;
                }
            has_atoms = 1;
        } else if (!strcmp(p, "Velocities") && has_atoms && !has_vel) {
            rc = read_velocities(rd, s, ids, seen);
            if (rc)
                goto out;
            has_vel = 1;
        } else if (!strcmp(p, "Masses")) {
            rc = skip_lines(rd, h.n_types, "Masses");
            if (rc)
                goto out;
        } else if (!strcmp(p, "Velocities") && !has_atoms) {
            rc = fail(rd, "Velocities before Atoms is not supported");
            goto out;
        } else {
            rc = fail(rd, "unexpected line '%s' (known sections: Atoms, Velocities, Masses)", p);
            goto out;
        }
    }
    if (!has_atoms)
        rc = fail(rd, "no Atoms section");
    else if (dem_system_check_positions(s)) {
        snprintf(rd->errmsg, rd->errmsg_size, "%s: %s", rd->path, s->errmsg);
        rc = DEM_EFORMAT;
    }
out:
    free(ids);
    free(seen);
    return rc;
}

int dem_lammps_read(struct dem_system *s, const char *path)
{
    char msg[sizeof s->errmsg];
    struct reader rd = {.path = path, .errmsg = msg, .errmsg_size = sizeof msg};
    memset(s, 0, sizeof *s);
    /* a regular file with data, opened without blocking (a FIFO is refused, not waited on) */
    const int fd = dem_file_open_input(path, s->errmsg, sizeof s->errmsg);
    struct stat st;
    if (fd < 0)
        return fd;
    rd.size = fstat(fd, &st) == 0 ? (long long)st.st_size : 0;
    rd.fp = fdopen(fd, "r");
    if (!rd.fp) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot open '%s': %s", path, strerror(errno));
        close(fd);
        return DEM_EIO;
    }
    int rc = read_body(&rd, s);
    if (!rc && ferror(rd.fp)) {
        snprintf(msg, sizeof msg, "cannot read '%s': %s", path, strerror(errno));
        rc = DEM_EIO;
    }
    fclose(rd.fp);
    free(rd.line);
    if (rc) {
        dem_system_release(s);
        memcpy(s->errmsg, msg, sizeof msg);
    }
    return rc;
}

static void write_body(FILE *fp, const struct dem_system *s)
{
    const struct dem_box *b = &s->box;
    int32_t n_types = 1;
    for (size_t i = 0; i < s->n; i++)
        n_types = s->type[i] > n_types ? s->type[i] : n_types;
    fprintf(fp, "LAMMPS data file written by demq-engine %s, timestep = %llu\n\n", DEM_VERSION,
            (unsigned long long)s->step);
    fprintf(fp, "%zu atoms\n%d atom types\n\n", s->n, (int)n_types);
    fprintf(fp, "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n-0.5 0.5 zlo zhi\n\n", b->xlo,
            b->xlo + b->lx, b->ylo, b->ylo + b->ly);
    fprintf(fp, "Atoms # sphere\n\n");
    for (size_t i = 0; i < s->n; i++) {
        /* LAMMPS's density column is per 3D volume: rmass = 4/3 pi r^3 density */
        const double r = s->r[i];
        const double density = DEM_PI * r * r / (4.0 / 3.0 * DEM_PI * r * r * r);
        fprintf(fp, "%lld %d %.17g %.17g %.17g %.17g 0 %d %d 0\n", (long long)s->id[i],
                (int)s->type[i], 2.0 * r, density, s->x[i], s->y[i], (int)s->ix[i], (int)s->iy[i]);
    }
    fprintf(fp, "\nVelocities\n\n");
    for (size_t i = 0; i < s->n; i++)
        fprintf(fp, "%lld %.17g %.17g 0 0 0 %.17g\n", (long long)s->id[i], s->vx[i], s->vy[i],
                s->w[i]);
}

/* A device or a FIFO (/dev/stdout, a pipe to a reader) is written in place, never replaced. */
static int write_stream(struct dem_system *s, const char *path)
{
    const int fd = dem_file_open_stream(path, s->errmsg, sizeof s->errmsg);
    if (fd < 0)
        return fd;
    FILE *fp = fdopen(fd, "w");
    if (!fp) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot write '%.400s': %s", path, strerror(errno));
        close(fd);
        return DEM_EIO;
    }
    write_body(fp, s);
    return dem_file_close_stream(fp, path, s->errmsg, sizeof s->errmsg);
}

int dem_lammps_write(struct dem_system *s, const char *path)
{
    char tmp[PATH_MAX];
    const int kind = dem_file_begin_state_write(s, path, tmp, sizeof tmp);
    if (kind < 0)
        return kind;
    if (kind == DEM_FILE_STREAM)
        return write_stream(s, path);
    FILE *fp = fopen(tmp, "w");
    if (!fp) {
        snprintf(s->errmsg, sizeof s->errmsg, "cannot create '%.400s': %s", tmp, strerror(errno));
        return DEM_EIO;
    }
    write_body(fp, s);
    return dem_file_commit(fp, tmp, path, s->errmsg, sizeof s->errmsg);
}
