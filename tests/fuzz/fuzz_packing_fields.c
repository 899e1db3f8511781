/* fuzz_packing_fields.c - libFuzzer target: the packing reader (engine/io/packing.c, h5.c) on
 * valid HDF5 files with hostile contents. fuzz_packing feeds raw bytes, which mostly tests
 * HDF5's own parser of the format (and finds its bugs, tests/fuzz/known/); here the bytes are
 * decoded into choices and the file is written by the HDF5 library itself, so every input
 * reaches the engine's checks:
 * - each root attribute (schema/packing.md) well-formed, missing (or there when it should not
 *   be), of another type (double, integer, fixed or variable string), size or rank, or empty;
 * - each dataset well-formed, missing, of another rank, row or column count (shapes that
 *   disagree with n), class or size of number; declared huge (up to 2^40 rows) with no data,
 *   sparse chunks or compressed chunks and a fill value; chunked (filtered, extendible) or
 *   compact; a group or a soft link (dangling too); an external link, external raw data or a
 *   virtual dataset, pointing to a FIFO no process writes, a missing file or the file itself;
 * - values from tables of hostile doubles (NaN, +-inf, +-0, denormals, 1e308, ...) and
 *   integers (indices just past n, 2^31 - 1, -1, ...), or raw bytes;
 * - n small (1 to 4096 disks written) or hostile (0, 2^20, DEMQ_N_MAX + 1, 2^64 - 1, ...).
 * A byte past the input's end reads as 0, the well-formed choice: the empty input is a valid
 * packing of 1 disk, one byte more (99) of 100. The file is then read as `demq-engine
 * integrate` and `run --packing` read it (dem_packing_load), set up and advanced 3 steps
 * (fuzz_config.h), and a copy prepared as a shear cell and sheared 3 steps as a job does
 * (job.c start_fresh). A crash, leak, UBSan report, hang or memory past -rss_limit_mb is a
 * finding; a refusal must say why. Seeds: tests/fuzz/corpus/packing_fields/, written by
 * packing_fields_seeds.py (what one decodes to and how it is answered:
 * DEMQ_FUZZ_PRINT=1 build-fuzz/tests/fuzz_packing_fields FILE). */
#include <float.h>
#include <math.h>
#include <sys/stat.h>

#include <hdf5.h>

#include "contract.h"
#include "fuzz_config.h"

/* Rows of data written at most (a larger n is declared, never written in full) */
#define ROWS_MAX 4096

static int verbose = -1;   /* DEMQ_FUZZ_PRINT set: say what an input decodes to */
static uint64_t decoded_n; /* the input's n, for integer attributes near it */
static char fifo_path[80]; /* a FIFO no process writes: external links and data point to it */

static void remove_fifo(void)
{
    remove(fifo_path);
}

struct in {
    const uint8_t *p;
    size_t n;
};

/* The next byte, 0 once the input is used up: then every choice is the well-formed one. */
static unsigned take(struct in *in)
{
    if (!in->n)
        return 0;
    in->n--;
    return *in->p++;
}

static uint64_t take_u64(struct in *in)
{
    uint64_t v = 0;
    for (int k = 0; k < 8; k++)
        v = v << 8 | take(in);
    return v;
}

static double take_raw_double(struct in *in)
{
    const uint64_t bits = take_u64(in);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

static const double hostile_doubles[] = {
    NAN,     -NAN,         INFINITY, -INFINITY,    0.0,
    -0.0,    -1.0,         1e-310,   4.9e-324,     DBL_MIN,
    DBL_MAX, -DBL_MAX,     1e308,    -1e308,       1e300,
    1e-300,  0.5,          1.0,      2.0,          9007199254740993.0,
    1e7,     -1e7,         1e16,     DBL_EPSILON,  0.7,
    1e-3,    4294967296.0, -0.5,     2147483648.0, 1e-9};
#define N_HOSTILE_DOUBLES (sizeof hostile_doubles / sizeof hostile_doubles[0])

/* A hostile double, or 8 raw bytes (one choice in 8). */
static double take_double(struct in *in)
{
    const unsigned b = take(in);
    if (b % 8 == 7)
        return take_raw_double(in);
    return hostile_doubles[(b / 8) % N_HOSTILE_DOUBLES];
}

static int64_t take_int(struct in *in, uint64_t n)
{
    static const int64_t table[] = {0,
                                    -1,
                                    1,
                                    2,
                                    INT32_MAX,
                                    INT32_MIN,
                                    UINT32_MAX,
                                    (int64_t)1 << 30,
                                    -((int64_t)1 << 30),
                                    INT64_MAX,
                                    INT64_MIN,
                                    1073741823,
                                    -1073741824,
                                    3};
    const unsigned b = take(in);
    switch (b % 4) {
    case 0:
        return table[(b / 4) % (sizeof table / sizeof table[0])];
    case 1:
        /* near n: indices just past the end (in unsigned arithmetic: n may be 2^64 - 1) */
        return (int64_t)(n + (uint64_t)(int64_t)(int8_t)take(in));
    case 2:
        return (int64_t)take_u64(in);
    default:
        return (int8_t)take(in);
    }
}

/* ---- the well-formed packing ------------------------------------------------------------ */

struct good {
    uint64_t n;  /* the attribute */
    size_t rows; /* rows of per-disk data made (n, at most ROWS_MAX) */
    size_t m;    /* contacts */
    double box[4];
    int64_t *id;
    int32_t *type;
    double *radius, *omega, *position, *velocity;
    int32_t *image;
    uint32_t *pair;
    double *spring;
};

/* Disks of radius 0.5 and 0.7 (alternately) on a square grid of pitch 1.15: each touches its
 * right-hand neighbour (0.5 + 0.7 > 1.15), listed as a contact with a small spring. */
static int good_make(struct good *g, uint64_t n)
{
    memset(g, 0, sizeof *g);
    g->n = n;
    g->rows = n < ROWS_MAX ? (size_t)n : ROWS_MAX;
    const size_t rows = g->rows ? g->rows : 1, side = (size_t)ceil(sqrt((double)rows));
    const double pitch = 1.15, l = fmax(pitch * (double)side, 8.0);
    g->box[2] = g->box[3] = l;
    g->id = calloc(rows, sizeof *g->id);
    g->type = calloc(rows, sizeof *g->type);
    g->radius = calloc(rows, sizeof *g->radius);
    g->omega = calloc(rows, sizeof *g->omega);
    g->position = calloc(2 * rows, sizeof *g->position);
    g->velocity = calloc(2 * rows, sizeof *g->velocity);
    g->image = calloc(2 * rows, sizeof *g->image);
    g->pair = calloc(2 * rows, sizeof *g->pair);
    g->spring = calloc(2 * rows, sizeof *g->spring);
    if (!g->id || !g->type || !g->radius || !g->omega || !g->position || !g->velocity ||
        !g->image || !g->pair || !g->spring)
        return -1;
    for (size_t i = 0; i < g->rows; i++) {
        const size_t row = i / side, col = i % side;
        g->id[i] = (int64_t)i + 1;
        g->type[i] = 1 + (int32_t)(i % 2);
        g->radius[i] = i % 2 ? 0.7 : 0.5;
        g->position[2 * i] = 0.6 + pitch * (double)col;
        g->position[2 * i + 1] = 0.6 + pitch * (double)row;
        g->velocity[2 * i] = 1e-3 * (double)(i % 3) - 1e-3;
        g->velocity[2 * i + 1] = 1e-3 * (double)(i % 5) - 2e-3;
        if (col + 1 < side && i + 1 < g->rows) {
            g->pair[2 * g->m] = (uint32_t)i;
            g->pair[2 * g->m + 1] = (uint32_t)i + 1;
            g->spring[2 * g->m] = 1e-4;
            g->spring[2 * g->m + 1] = -1e-4;
            g->m++;
        }
    }
    return 0;
}

static void good_free(struct good *g)
{
    free(g->id);
    free(g->type);
    free(g->radius);
    free(g->omega);
    free(g->position);
    free(g->velocity);
    free(g->image);
    free(g->pair);
    free(g->spring);
}

/* ---- attributes ------------------------------------------------------------------------- */

enum kind { K_STRING, K_U64, K_DOUBLE, K_DOUBLE4 };

static void say(const char *what, const char *name, unsigned op)
{
    if (verbose)
        fprintf(stderr, "%s %s: choice %u\n", what, name, op);
}

static void write_attr(hid_t file, const char *name, hid_t type, hid_t space, const void *v)
{
    hid_t a = H5Acreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
        H5Awrite(a, type, v);
        H5Aclose(a);
    }
}

static void attr_scalar(hid_t file, const char *name, hid_t type, const void *v)
{
    hid_t space = H5Screate(H5S_SCALAR);
    write_attr(file, name, type, space, v);
    H5Sclose(space);
}

static void attr_string(hid_t file, const char *name, const char *v, size_t len, H5T_str_t pad)
{
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, len ? len : 1);
    H5Tset_strpad(type, pad);
    char *buf = calloc(1, len + 1);
    if (buf) {
        memcpy(buf, v, len);
        attr_scalar(file, name, type, buf);
    }
    free(buf);
    H5Tclose(type);
}

static const char *const hostile_strings[] = {
    "",     "demq-packing", "demq-packin", "demq-packing ", "DEMQ-PACKING", "jam",    "none",
    "fire", "viscous",      "fire\n",      "0.3.0",         "\xff\xfe",     "jam\0x", "%s%n%s"};

/* One root attribute, as the choice byte says: 0 well-formed (present or absent as a good file
 * has it), then absent/present the other way, another type, size or rank. */
static void fuzz_attr(struct in *in, hid_t file, const char *name, enum kind kind, const void *good,
                      int present)
{
    const unsigned op = take(in) % 10;
    say("attribute", name, op);
    if (op == 1)
        present = !present;
    if (op <= 1) {
        if (!present)
            return;
        switch (kind) {
        case K_STRING:
            attr_string(file, name, good, strlen(good), H5T_STR_NULLTERM);
            break;
        case K_U64:
            attr_scalar(file, name, H5T_NATIVE_UINT64, good);
            break;
        case K_DOUBLE:
            attr_scalar(file, name, H5T_NATIVE_DOUBLE, good);
            break;
        case K_DOUBLE4: {
            hsize_t four = 4;
            hid_t space = H5Screate_simple(1, &four, NULL);
            write_attr(file, name, H5T_NATIVE_DOUBLE, space, good);
            H5Sclose(space);
            break;
        }
        }
        return;
    }
    switch (op) {
    case 2: { /* a double, whatever the attribute is */
        const double v = take_double(in);
        attr_scalar(file, name, H5T_NATIVE_DOUBLE, &v);
        break;
    }
    case 3: { /* an integer of some width and sign */
        static const hid_t *types[] = {&H5T_NATIVE_UINT64_g, &H5T_NATIVE_INT64_g,
                                       &H5T_NATIVE_INT32_g, &H5T_NATIVE_UINT8_g};
        const hid_t type = *types[take(in) % 4];
        const int64_t v = take_int(in, decoded_n);
        /* the value converted to the file's type by HDF5 (clamped where it does not fit) */
        hid_t space = H5Screate(H5S_SCALAR);
        hid_t a = H5Acreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
        if (a >= 0) {
            H5Awrite(a, H5T_NATIVE_INT64, &v);
            H5Aclose(a);
        }
        H5Sclose(space);
        break;
    }
    case 4: { /* a fixed-length string from the table */
        const char *v =
            hostile_strings[take(in) % (sizeof hostile_strings / sizeof *hostile_strings)];
        const unsigned pad = take(in) % 3;
        attr_string(file, name, v, strlen(v) + (pad == 0),
                    pad == 0   ? H5T_STR_NULLTERM
                    : pad == 1 ? H5T_STR_NULLPAD
                               : H5T_STR_SPACEPAD);
        break;
    }
    case 5: { /* a fixed-length string of raw bytes, up to 255 long (longer than any buffer) */
        char buf[256];
        const size_t len = take(in);
        for (size_t k = 0; k < len; k++)
            buf[k] = (char)take(in);
        attr_string(file, name, buf, len, take(in) % 2 ? H5T_STR_NULLPAD : H5T_STR_NULLTERM);
        break;
    }
    case 6: { /* a variable-length string */
        hid_t type = H5Tcopy(H5T_C_S1);
        H5Tset_size(type, H5T_VARIABLE);
        const char *v = take(in) % 2 ? good : "demq-packing";
        attr_scalar(file, name, type, kind == K_STRING ? &v : &(const char *){"1"});
        H5Tclose(type);
        break;
    }
    case 7:   /* an array of 0 to 7 values of the right class, rank 1 or 2 */
    case 8: { /* the same, of the other class */
        const unsigned b = take(in);
        hsize_t dims[2] = {b % 8, 1 + (b / 8) % 3};
        const int rank = b & 64 ? 2 : 1;
        double v[24];
        for (size_t k = 0; k < 24; k++)
            v[k] = take_double(in);
        const int is_double = (kind == K_DOUBLE || kind == K_DOUBLE4) == (op == 7);
        uint64_t u[24];
        for (size_t k = 0; k < 24; k++)
            u[k] = (uint64_t)(int64_t)(isfinite(v[k]) && fabs(v[k]) < 1e18 ? v[k] : 1);
        hid_t space = H5Screate_simple(rank, dims, NULL);
        write_attr(file, name, is_double ? H5T_NATIVE_DOUBLE : H5T_NATIVE_UINT64, space,
                   is_double ? (const void *)v : (const void *)u);
        H5Sclose(space);
        break;
    }
    default: { /* a null dataspace: an attribute with no value at all */
        hid_t space = H5Screate(H5S_NULL);
        hid_t a = H5Acreate2(file, name, kind == K_STRING ? H5T_C_S1 : H5T_NATIVE_DOUBLE, space,
                             H5P_DEFAULT, H5P_DEFAULT);
        if (a >= 0)
            H5Aclose(a);
        H5Sclose(space);
        break;
    }
    }
}

static void fuzz_attrs(struct in *in, hid_t file, const struct good *g, int is_jam)
{
    struct dem_law law;
    dem_law_paper(&law, 0.5);
    struct dem_jam_params p;
    dem_jam_defaults(&p);
    const uint64_t one = 1, zero = 0, seed = 7, m = g->m, steps = 1000;
    const double phi = 0.84, pressure = 4e-3, sigma[4] = {4e-3, 1e-5, 1e-5, 4e-3}, z = 4.1,
                 rattlers = 0.05;
    const struct {
        const char *name;
        enum kind kind;
        const void *good;
        int jam_only;
    } attrs[] = {{"format", K_STRING, "demq-packing", 0},
                 {"format_version", K_U64, &one, 0},
                 {"engine_version", K_STRING, DEM_VERSION, 0},
                 {"n", K_U64, &g->n, 0},
                 {"step", K_U64, &zero, 0},
                 {"kn", K_DOUBLE, &law.kn, 0},
                 {"kt", K_DOUBLE, &law.kt, 0},
                 {"gamma_n", K_DOUBLE, &law.gamma_n, 0},
                 {"gamma_t", K_DOUBLE, &law.gamma_t, 0},
                 {"mu", K_DOUBLE, &law.mu, 0},
                 {"dt", K_DOUBLE, &law.dt, 0},
                 {"protocol", K_STRING, is_jam ? "jam" : "none", 0},
                 {"phi", K_DOUBLE, &phi, 0},
                 {"pressure", K_DOUBLE, &pressure, 0},
                 {"sigma", K_DOUBLE4, sigma, 0},
                 {"z", K_DOUBLE, &z, 0},
                 {"rattler_fraction", K_DOUBLE, &rattlers, 0},
                 {"n_contacts", K_U64, &m, 0},
                 {"seed", K_U64, &seed, 1},
                 {"target_pressure", K_DOUBLE, &p.pressure, 1},
                 {"pressure_tol", K_DOUBLE, &p.pressure_tol, 1},
                 {"dphi", K_DOUBLE, &p.dphi, 1},
                 {"phi_fine", K_DOUBLE, &p.phi_fine, 1},
                 {"dphi_coarse", K_DOUBLE, &p.dphi_coarse, 1},
                 {"pressure_zero", K_DOUBLE, &p.pressure_zero, 1},
                 {"phi_start", K_DOUBLE, &p.phi_start, 1},
                 {"relaxation", K_STRING, "fire", 1},
                 {"damping", K_DOUBLE, &p.damping, 1},
                 {"fire_dt_max", K_DOUBLE, &p.fire_dt_max, 1},
                 {"fire_alpha_start", K_DOUBLE, &p.fire_alpha_start, 1},
                 {"force_tol", K_DOUBLE, &p.force_tol, 1},
                 {"final_force_tol", K_DOUBLE, &p.final_force_tol, 1},
                 {"ke_tol", K_DOUBLE, &p.ke_tol, 1},
                 {"max_relax_steps", K_U64, &steps, 1},
                 {"phi_max", K_DOUBLE, &p.phi_max, 1},
                 {"skin", K_DOUBLE, &p.skin, 1},
                 {"n_compressions", K_U64, &steps, 1},
                 {"n_jumps", K_U64, &zero, 1},
                 {"n_relaxations", K_U64, &steps, 1},
                 {"n_dem_steps", K_U64, &steps, 1},
                 {"n_bisections", K_U64, &zero, 1}};
    for (size_t k = 0; k < sizeof attrs / sizeof attrs[0]; k++)
        fuzz_attr(in, file, attrs[k].name, attrs[k].kind, attrs[k].good,
                  !attrs[k].jam_only || is_jam);
}

/* ---- datasets --------------------------------------------------------------------------- */

struct dataset {
    const char *name;
    hid_t type;    /* as a good file has it */
    size_t rows;   /* declared by a good file (n, the contacts, or 4 for the box) */
    size_t cols;   /* 0: rank 1 */
    const void *v; /* good data, rows x max(cols, 1) of type */
    int is_float;
};

/* The dataset's values of its good type, some of them replaced as the value byte says. */
static void *values(struct in *in, const struct dataset *d, size_t count, size_t elem, uint64_t n)
{
    const size_t have = d->rows * (d->cols ? d->cols : 1);
    unsigned char *buf = calloc(count ? count : 1, elem);
    if (!buf)
        return NULL;
    memcpy(buf, d->v, (have < count ? have : count) * elem);
    const unsigned mode = take(in) % 4;
    if (mode == 0 || count == 0)
        return buf;
    /* mode 1: one value; 2: a handful at places drawn; 3: every value */
    const size_t times = mode == 1 ? 1 : mode == 2 ? 1 + take(in) % 8 : count;
    for (size_t t = 0; t < times && t < count; t++) {
        const size_t at = mode == 3 ? t : (take(in) | (size_t)take(in) << 8) % count;
        if (d->is_float) {
            const double v = take_double(in);
            memcpy(buf + at * elem, &v, elem); /* elem is 8: the good type is double */
        } else {
            const int64_t v = take_int(in, n);
            if (elem == 8) {
                memcpy(buf + at * elem, &v, 8);
            } else {
                const int32_t v32 = (int32_t)(uint32_t)v;
                memcpy(buf + at * elem, &v32, 4);
            }
        }
        if (mode == 3 && in->n == 0)
            break; /* the rest as good */
    }
    return buf;
}

static hid_t file_type_of(unsigned b, hid_t good)
{
    static const hid_t *types[] = {&H5T_NATIVE_FLOAT_g, &H5T_NATIVE_DOUBLE_g,  &H5T_NATIVE_INT32_g,
                                   &H5T_NATIVE_INT64_g, &H5T_NATIVE_UINT32_g,  &H5T_NATIVE_UINT8_g,
                                   &H5T_NATIVE_INT8_g,  &H5T_NATIVE_UINT64_g,  &H5T_IEEE_F64BE_g,
                                   &H5T_STD_I32BE_g,    &H5T_NATIVE_LDOUBLE_g, &H5T_NATIVE_INT16_g};
    if (b >= sizeof types / sizeof types[0])
        return H5Tcopy(good);
    return H5Tcopy(*types[b]);
}

/* Writes a dataset of file type ftype and shape dims (rank 0: scalar; maxdims NULL: fixed)
 * under the layout chosen, from data of memory type mtype (NULL: never written). */
static void write_dataset(hid_t file, const char *name, hid_t ftype, hid_t mtype, int rank,
                          const hsize_t *dims, const hsize_t *maxdims, hid_t dcpl, const void *data)
{
    hid_t space = rank ? H5Screate_simple(rank, dims, maxdims) : H5Screate(H5S_SCALAR);
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t d = H5Dcreate2(file, name, ftype, space, lcpl, dcpl, H5P_DEFAULT);
    if (d >= 0 && data)
        H5Dwrite(d, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    if (d >= 0)
        H5Dclose(d);
    H5Pclose(lcpl);
    H5Sclose(space);
}

static void fuzz_dataset(struct in *in, hid_t file, const struct dataset *d, uint64_t n)
{
    const unsigned op = take(in) % 14;
    say("dataset", d->name, op);
    const size_t elem = H5Tget_size(d->type);
    hsize_t dims[3] = {d->rows, d->cols, 1};
    int rank = d->cols ? 2 : 1;
    hid_t ftype = H5Tcopy(d->type), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const void *data = NULL;
    void *buf = NULL;
    hsize_t extendible[3] = {H5S_UNLIMITED, d->cols, 1};
    const hsize_t *maxdims_of = NULL; /* NULL: fixed size */
    switch (op) {
    case 1: /* missing */
        goto done;
    case 2: { /* another rank: scalar, 1, 2 or 3 */
        const unsigned b = take(in) % 4;
        rank = (int)b;
        if (rank >= 2 && !d->cols)
            dims[1] = 1;
        if (rank == 1 && d->cols)
            dims[0] *= d->cols;
        break;
    }
    case 3: { /* rows off n (or m): a few more or fewer, or none */
        const int delta = (int8_t)take(in);
        dims[0] = delta < 0 && (size_t)-delta > d->rows ? 0 : (hsize_t)((int64_t)d->rows + delta);
        if (dims[0] > ROWS_MAX + 256)
            dims[0] = ROWS_MAX + 256;
        break;
    }
    case 4: /* columns: 0 to 4 */
        dims[1] = take(in) % 5;
        rank = 2;
        break;
    case 5: /* another type of number (data converted by HDF5, clamped) */
        H5Tclose(ftype);
        ftype = file_type_of(take(in) % 13, d->type);
        break;
    case 6: { /* a fixed string, an opaque or a compound type of the same size */
        H5Tclose(ftype);
        const unsigned b = take(in) % 3;
        if (b == 0) {
            ftype = H5Tcopy(H5T_C_S1);
            H5Tset_size(ftype, elem);
        } else if (b == 1) {
            ftype = H5Tcreate(H5T_OPAQUE, elem);
        } else {
            ftype = H5Tcreate(H5T_COMPOUND, elem);
            H5Tinsert(ftype, "v", 0, elem == 8 ? H5T_NATIVE_INT64 : H5T_NATIVE_INT32);
        }
        /* raw bytes: the file holds what the good data's bytes are, in another type */
        write_dataset(file, d->name, ftype, ftype, rank, dims, NULL, dcpl, d->v);
        goto done;
    }
    case 7: { /* declared huge, not written in full: layouts of little or no storage */
        static const uint64_t huge[] = {1u << 20, 10000000, 10000001, (uint64_t)1 << 32,
                                        (uint64_t)1 << 40};
        const unsigned b = take(in);
        dims[0] = b % 6 == 5 ? n : huge[b % 6 % 5];
        if (dims[0] > ((uint64_t)1 << 40))
            dims[0] = (uint64_t)1 << 40;
        const unsigned how = (b / 8) % 4;
        /* fill value (read where nothing was written) */
        if (take(in) % 2) {
            const double fill = take_double(in);
            int64_t ifill = isfinite(fill) && fabs(fill) < 1e18 ? (int64_t)fill : 1;
            int32_t ifill32 = (int32_t)ifill;
            H5Pset_fill_value(dcpl,
                              d->is_float ? H5T_NATIVE_DOUBLE
                              : elem == 8 ? H5T_NATIVE_INT64
                                          : H5T_NATIVE_INT32,
                              d->is_float ? (const void *)&fill
                              : elem == 8 ? (const void *)&ifill
                                          : (const void *)&ifill32);
        }
        if (how == 0) { /* contiguous, never written */
            H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_LATE);
            write_dataset(file, d->name, ftype, d->type, rank, dims, NULL, dcpl, NULL);
            goto done;
        }
        hsize_t chunk[3] = {1 + take(in) % 64, dims[1] ? dims[1] : 1, 1};
        if (chunk[0] > dims[0] && dims[0] > 0)
            chunk[0] = dims[0];
        /* past 2^16 chunks, an extendible dataset: its chunk index (a B-tree, or the newest
         * format's extensible array) holds the chunks written; a fixed-size one's (the
         * newest format's fixed array) would hold all 2^40 of them, in the harness's memory */
        const hsize_t unlimited[2] = {H5S_UNLIMITED, dims[1]};
        const hsize_t *maxdims = dims[0] / chunk[0] > 65536 ? unlimited : NULL;
        H5Pset_chunk(dcpl, rank, chunk);
        if (how == 3)
            H5Pset_deflate(dcpl, 1);
        if (how == 1) { /* chunked, never written */
            write_dataset(file, d->name, ftype, d->type, rank, dims, maxdims, dcpl, NULL);
            goto done;
        }
        /* chunked (compressed with how 3), only the first chunk's rows written */
        const size_t cols = d->cols ? d->cols : 1;
        buf = values(in, d, chunk[0] * cols, elem, n);
        if (!buf)
            goto done;
        hsize_t start[3] = {0, 0, 0};
        hid_t space = H5Screate_simple(rank, dims, maxdims);
        hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
        H5Pset_create_intermediate_group(lcpl, 1);
        hid_t ds = H5Dcreate2(file, d->name, ftype, space, lcpl, dcpl, H5P_DEFAULT);
        hid_t mem = H5Screate_simple(rank, chunk, NULL);
        if (ds >= 0 && H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, chunk, NULL) >= 0)
            H5Dwrite(ds, d->type, mem, space, H5P_DEFAULT, buf);
        H5Sclose(mem);
        if (ds >= 0)
            H5Dclose(ds);
        H5Pclose(lcpl);
        H5Sclose(space);
        goto done;
    }
    case 8: { /* the right shape, chunked (maybe extendible, filtered) or compact */
        const unsigned b = take(in);
        if (b % 4 == 3 && dims[0] * (d->cols ? d->cols : 1) * elem < 60000) {
            H5Pset_layout(dcpl, H5D_COMPACT);
        } else if (dims[0] > 0) {
            hsize_t chunk[2] = {1 + (take(in) % dims[0]), d->cols ? d->cols : 1};
            H5Pset_chunk(dcpl, rank, chunk);
            if (b & 4)
                H5Pset_shuffle(dcpl);
            if (b & 8)
                H5Pset_deflate(dcpl, 1 + b % 9);
            if (b & 16)
                H5Pset_fletcher32(dcpl);
            if (b & 32) {
                extendible[1] = dims[1];
                maxdims_of = extendible;
            }
        }
        break;
    }
    case 9: { /* a group where the dataset should be */
        hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
        H5Pset_create_intermediate_group(lcpl, 1);
        hid_t g = H5Gcreate2(file, d->name, lcpl, H5P_DEFAULT, H5P_DEFAULT);
        if (g >= 0)
            H5Gclose(g);
        H5Pclose(lcpl);
        goto done;
    }
    case 10: { /* a soft link: dangling, to the root group, to another dataset, or itself */
        static const char *const to[] = {"/nowhere",       "/", "/particles/radius", "/box",
                                         "/contacts/pair", NULL};
        const char *target = to[take(in) % 6];
        hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
        H5Pset_create_intermediate_group(lcpl, 1);
        H5Lcreate_soft(target ? target : d->name, file, d->name, lcpl, H5P_DEFAULT);
        H5Pclose(lcpl);
        goto done;
    }
    case 11: { /* an external link: to a FIFO, a file that is not there, or this file */
        const unsigned b = take(in) % 3;
        const char *to = b == 0 ? fifo_path : b == 1 ? "/nonexistent/demq-fuzz.h5" : fuzz_path;
        hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
        H5Pset_create_intermediate_group(lcpl, 1);
        H5Lcreate_external(to, take(in) % 2 ? "/box" : d->name, file, d->name, lcpl, H5P_DEFAULT);
        H5Pclose(lcpl);
        goto done;
    }
    case 12: { /* the data in an external raw file: a FIFO, /dev/zero, none, or this file */
        static const char *const to[] = {"/dev/zero", "/nonexistent/demq-fuzz.raw"};
        const unsigned b = take(in) % 4;
        const char *raw = b == 0 ? fifo_path : b == 3 ? fuzz_path : to[b - 1];
        hsize_t count = 1;
        for (int k = 0; k < rank; k++)
            count *= dims[k];
        H5Pset_external(dcpl, raw, 0, take(in) % 2 ? H5F_UNLIMITED : (hsize_t)(count * elem));
        /* never written: HDF5 would write into the external file */
        write_dataset(file, d->name, ftype, d->type, rank, dims, NULL, dcpl, NULL);
        goto done;
    }
    case 13: { /* a virtual dataset, mapped from a dataset of a FIFO or of this file */
        hid_t vspace = H5Screate_simple(rank, dims, NULL);
        H5Pset_virtual(dcpl, vspace, take(in) % 2 ? fifo_path : fuzz_path, d->name, vspace);
        write_dataset(file, d->name, ftype, d->type, rank, dims, NULL, dcpl, NULL);
        H5Sclose(vspace);
        goto done;
    }
    default: /* 0: well-formed */
        break;
    }
    {
        hsize_t count = 1;
        for (int k = 0; k < rank; k++)
            count *= dims[k];
        buf = values(in, d, (size_t)count, elem, n);
        data = buf;
        if (data)
            write_dataset(file, d->name, ftype, d->type, rank, dims, maxdims_of, dcpl,
                          count ? data : NULL);
    }
done:
    free(buf);
    H5Tclose(ftype);
    H5Pclose(dcpl);
}

static void fuzz_datasets(struct in *in, hid_t file, const struct good *g)
{
    const struct dataset ds[] = {
        {"/box", H5T_NATIVE_DOUBLE, 4, 0, g->box, 1},
        {"/particles/id", H5T_NATIVE_INT64, g->rows, 0, g->id, 0},
        {"/particles/type", H5T_NATIVE_INT32, g->rows, 0, g->type, 0},
        {"/particles/radius", H5T_NATIVE_DOUBLE, g->rows, 0, g->radius, 1},
        {"/particles/omega", H5T_NATIVE_DOUBLE, g->rows, 0, g->omega, 1},
        {"/particles/position", H5T_NATIVE_DOUBLE, g->rows, 2, g->position, 1},
        {"/particles/velocity", H5T_NATIVE_DOUBLE, g->rows, 2, g->velocity, 1},
        {"/particles/image", H5T_NATIVE_INT32, g->rows, 2, g->image, 0},
        {"/contacts/pair", H5T_NATIVE_UINT32, g->m, 2, g->pair, 0},
        {"/contacts/spring", H5T_NATIVE_DOUBLE, g->m, 2, g->spring, 1}};
    for (size_t k = 0; k < sizeof ds / sizeof ds[0]; k++)
        fuzz_dataset(in, file, &ds[k], g->n);
}

/* The particle count: small (1 to 100, or to ROWS_MAX), or one a reader must refuse or bound. */
static uint64_t take_n(struct in *in)
{
    static const uint64_t hostile[] = {0,
                                       (uint64_t)1 << 20, /* allowed, far more than the rows */
                                       DEMQ_N_MAX + 1,
                                       ((uint64_t)1 << 31) + 5,
                                       ((uint64_t)1 << 32) + 1,
                                       UINT64_MAX,
                                       (uint64_t)1 << 63,
                                       ROWS_MAX + 1};
    const unsigned b = take(in);
    if (b < 100)
        return 1 + b;
    if (b < 200)
        return 1 + ((uint64_t)take(in) << 8 | take(in)) % ROWS_MAX;
    return hostile[(b - 200) % (sizeof hostile / sizeof hostile[0])];
}

/* Decodes the input into the packing file at fuzz_path, written by HDF5 (in memory, then the
 * file at once). */
static void write_packing(const uint8_t *data, size_t size)
{
    struct in in = {data, size};
    struct good g;
    const uint64_t n = take_n(&in);
    decoded_n = n;
    const unsigned flags = take(&in);
    const int is_jam = !(flags & 1);
    if (verbose)
        fprintf(stderr, "n %llu, protocol %s, format %s\n", (unsigned long long)n,
                is_jam ? "jam" : "none", flags & 2 ? "latest" : "earliest");
    if (good_make(&g, n))
        abort();
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fapl_core(fapl, 1 << 16, 1);
    /* the newest object headers (attributes in dense storage past 8, v2 B-trees) or the oldest */
    if (flags & 2)
        H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
    hid_t file = H5Fcreate(fuzz_path, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    H5Pclose(fapl);
    if (file < 0)
        abort();
    fuzz_attrs(&in, file, &g, is_jam);
    fuzz_datasets(&in, file, &g);
    if (H5Fclose(file) < 0)
        abort();
    good_free(&g);
}

/* A copy of the system read, made into a shear cell and sheared as `demq-engine run --packing`
 * does (job.c start_fresh), 3 steps. */
static void shear(const struct dem_system *s, const struct dem_history *hist)
{
    struct dem_system c;
    if (dem_system_clone(&c, s))
        abort();
    struct dem_shear sh;
    struct dem_shear_params p;
    dem_shear_defaults(&p);
    p.inertial = 2e-3;
    dem_law_paper(&c.law, 0.5);
    int rc = dem_shear_prepare(&sh, &c, &p);
    if (!rc)
        rc = dem_system_setup_history(&c, 0.3, hist);
    if (!rc)
        rc = dem_shear_start(&sh, &c);
    for (int k = 0; !rc && k < 3; k++)
        rc = dem_shear_step(&sh, &c) < 0;
    if (verbose)
        fprintf(stderr, "sheared: %s\n", rc ? c.errmsg : "yes, 3 steps");
    dem_shear_release(&sh);
    dem_system_release(&c);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (verbose < 0) {
        verbose = getenv("DEMQ_FUZZ_PRINT") != NULL;
        snprintf(fifo_path, sizeof fifo_path, "%s.fifo", fuzz_path);
        if (mkfifo(fifo_path, 0600) != 0)
            abort();
        atexit(remove_fifo); /* before fuzz_config.h's removal of the directory */
    }
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    write_packing(data, size);
    struct dem_system s;
    struct dem_history hist;
    if (fuzz_load(&s, &hist, fuzz_path)) {
        if (verbose)
            fprintf(stderr, "refused: %s\n", s.errmsg);
        return 0;
    }
    if (verbose)
        fprintf(stderr, "read: %zu disks, %zu contacts\n", s.n, hist.n);
    shear(&s, &hist);
    const int rc = fuzz_integrate(&s, &hist);
    if (verbose)
        fprintf(stderr, "set up: %s\n", rc ? s.errmsg : "yes, 3 steps run");
    return 0;
}
