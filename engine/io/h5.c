/* h5.c - thin, checked wrappers over the HDF5 C API for the engine's file formats: every
 * herr_t is checked, the first failure is kept as a message naming the file and the object,
 * and the HDF5 error stack is never printed (the library does not write to stderr). */
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem_h5.h"
#include "dem_io.h"

static int dem_h5_fail(struct dem_h5 *h, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

static int dem_h5_fail(struct dem_h5 *h, const char *fmt, ...)
{
    if (h->failed)
        return DEM_EIO;
    h->failed = 1;
    int len = snprintf(h->errmsg, h->errmsg_size, "'%.300s': ", h->path);
    va_list ap;
    va_start(ap, fmt);
    if (len > 0 && (size_t)len < h->errmsg_size)
        vsnprintf(h->errmsg + len, h->errmsg_size - (size_t)len, fmt, ap);
    va_end(ap);
    return DEM_EFORMAT;
}

static void quiet(void)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

static int create(struct dem_h5 *h, const char *path, size_t userblock, size_t size_hint,
                  char *errmsg, size_t size)
{
    quiet();
    *h = (struct dem_h5){.errmsg = errmsg,
                         .errmsg_size = size,
                         .lapl = H5P_DEFAULT,
                         .path = path,
                         .in_memory = 1,
                         .userblock = userblock};
    hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    h->file = -1;
    if (fcpl >= 0 && fapl >= 0 && (!userblock || H5Pset_userblock(fcpl, (hsize_t)userblock) >= 0) &&
        H5Pset_fapl_core(fapl, size_hint > (1u << 16) ? size_hint : (1u << 16), 0) >= 0)
        h->file = H5Fcreate(path, H5F_ACC_TRUNC, fcpl, fapl);
    if (fcpl >= 0)
        H5Pclose(fcpl);
    if (fapl >= 0)
        H5Pclose(fapl);
    if (h->file < 0) {
        dem_h5_fail(h, "cannot create the file");
        return DEM_EIO;
    }
    return DEM_OK;
}

int dem_h5_create(struct dem_h5 *h, const char *path, char *errmsg, size_t size)
{
    return create(h, path, 0, 1u << 20, errmsg, size);
}

int dem_h5_create_userblock(struct dem_h5 *h, const char *path, size_t userblock, size_t size_hint,
                            char *errmsg, size_t size)
{
    return create(h, path, userblock, size_hint, errmsg, size);
}

/* Writes the in-memory image to h->path and fsyncs it (a stream, written in place, is not
 * fsync'ed: pipes and devices cannot be). Each system call is a failure point of fault
 * builds (h->fault). */
static int write_image(struct dem_h5 *h, const unsigned char *image, size_t len)
{
    int fd = h->is_stream ? dem_file_open_stream(h->path, h->errmsg, h->errmsg_size)
                          : open(h->path, O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (fd < 0) {
        if (h->is_stream)
            h->failed = 1; /* the message is there */
        else
            dem_h5_fail(h, "cannot create: %s", strerror(errno));
        return DEM_EIO;
    }
    size_t off = 0;
    int err = 0;
    const char *what = "write";
    while (off < len) {
        if ((err = dem_file_fault(h->fault, "write")))
            break;
        ssize_t w = write(fd, image + off, len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            err = w < 0 ? errno : EIO;
            break;
        }
        off += (size_t)w;
    }
    if (!err && !h->is_stream && ((err = dem_file_fault(h->fault, "fsync")) || fsync(fd) != 0)) {
        err = err ? err : errno;
        what = "fsync";
    }
    const int err_close = err ? 0 : dem_file_fault(h->fault, "close");
    if ((close(fd) != 0 || err_close) && !err) {
        err = err_close ? err_close : errno;
        what = "close";
    }
    if (err) {
        dem_h5_fail(h, "cannot %s: %s", what, strerror(err));
        return DEM_EIO;
    }
    return DEM_OK;
}

/* The traversal of an external link, refused: a file read names no other file (one that is a
 * FIFO would block the read forever; one that is not names what is read from the host). */
static herr_t no_external_link(const char *parent_file, const char *parent_group,
                               const char *child_file, const char *child_object,
                               unsigned *acc_flags, hid_t fapl, void *ctx)
{
    (void)parent_file;
    (void)parent_group;
    (void)child_file;
    (void)child_object;
    (void)acc_flags;
    (void)fapl;
    (void)ctx;
    return -1;
}

int dem_h5_open(struct dem_h5 *h, const char *path, char *errmsg, size_t size)
{
    quiet();
    *h = (struct dem_h5){
        .file = -1, .lapl = H5P_DEFAULT, .errmsg = errmsg, .errmsg_size = size, .path = path};
    /* HDF5 opens by name and would block on a FIFO: a regular file with data, or nothing */
    int rc = dem_file_check_input(path, errmsg, size);
    if (rc) {
        h->failed = 1;
        return rc;
    }
    htri_t is = H5Fis_hdf5(path); /* H5Fis_accessible is 1.12; Debian 12 has 1.10 */
    if (is <= 0) {
        dem_h5_fail(h, is < 0 ? "cannot open" : "not an HDF5 file");
        return is < 0 ? DEM_EIO : DEM_EFORMAT;
    }
    /* a dataset access list: it is a link access list too (H5Lexists, H5Aexists_by_name) */
    hid_t lapl = H5Pcreate(H5P_DATASET_ACCESS);
    if (lapl < 0 || H5Pset_elink_cb(lapl, no_external_link, NULL) < 0) {
        if (lapl >= 0)
            H5Pclose(lapl);
        dem_h5_fail(h, "cannot make the access properties");
        return DEM_EIO;
    }
    h->lapl = lapl;
    h->file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (h->file < 0) {
        H5Pclose(h->lapl);
        h->lapl = H5P_DEFAULT;
        dem_h5_fail(h, "cannot open the file");
        return DEM_EIO;
    }
    return DEM_OK;
}

int dem_h5_close(struct dem_h5 *h)
{
    int failed = h->failed;
    unsigned char *image = NULL;
    ssize_t len = 0;
    if (h->in_memory && h->file >= 0 && !failed) {
        if (H5Fflush(h->file, H5F_SCOPE_GLOBAL) < 0) {
            dem_h5_fail(h, "cannot flush the file");
            failed = 1;
        }
    }
    if (h->in_memory && h->file >= 0 && !failed) {
        /* the image is the HDF5 data without the user block, which goes in front of it */
        const size_t ub = h->userblock;
        len = H5Fget_file_image(h->file, NULL, 0);
        image = len > 0 ? calloc(1, ub + (size_t)len) : NULL;
        if (!image || H5Fget_file_image(h->file, image + ub, (size_t)len) != len) {
            dem_h5_fail(h, "cannot take the file image");
            failed = 1;
        }
    }
    if (h->file >= 0 && H5Fclose(h->file) < 0 && !failed) {
        dem_h5_fail(h, "cannot close the file");
        failed = 1;
    }
    h->file = -1;
    if (h->lapl != H5P_DEFAULT)
        H5Pclose(h->lapl);
    h->lapl = H5P_DEFAULT;
    int rc = failed ? (h->failed ? DEM_EFORMAT : DEM_EIO) : DEM_OK;
    if (!rc && h->in_memory) {
        const size_t total = h->userblock + (size_t)len;
        if (h->fill)
            h->fill(image, total, h->fill_ctx);
        rc = write_image(h, image, total);
    }
    free(image);
    return rc;
}

static hid_t no_times(hid_t cls)
{
    hid_t p = H5Pcreate(cls);
    if (p >= 0 && H5Pset_obj_track_times(p, 0) < 0) {
        H5Pclose(p);
        return -1;
    }
    return p;
}

int dem_h5_group(struct dem_h5 *h, const char *name)
{
    if (h->failed)
        return DEM_EFORMAT;
    hid_t gcpl = no_times(H5P_GROUP_CREATE);
    hid_t g = gcpl >= 0 ? H5Gcreate2(h->file, name, H5P_DEFAULT, gcpl, H5P_DEFAULT) : -1;
    if (gcpl >= 0)
        H5Pclose(gcpl);
    if (g < 0 || H5Gclose(g) < 0)
        return dem_h5_fail(h, "cannot create group '%s'", name);
    return DEM_OK;
}

int dem_h5_write_nd(struct dem_h5 *h, const char *name, hid_t type, int rank, const size_t *shape,
                    const void *data)
{
    if (h->failed)
        return DEM_EFORMAT;
    hsize_t dims[8];
    hsize_t count = 1;
    if (rank < 1 || rank > 8)
        return dem_h5_fail(h, "dataset '%s': rank %d", name, rank);
    for (int d = 0; d < rank; d++) {
        dims[d] = shape[d];
        count *= dims[d];
    }
    hid_t space = H5Screate_simple(rank, dims, NULL);
    hid_t dcpl = no_times(H5P_DATASET_CREATE);
    hid_t d = (space >= 0 && dcpl >= 0)
                  ? H5Dcreate2(h->file, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT)
                  : -1;
    herr_t st =
        d >= 0 && (count == 0 || H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0) ? 0
                                                                                              : -1;
    if (d >= 0 && H5Dclose(d) < 0)
        st = -1;
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (space >= 0)
        H5Sclose(space);
    return st < 0 ? dem_h5_fail(h, "cannot write dataset '%s'", name) : DEM_OK;
}

int dem_h5_write(struct dem_h5 *h, const char *name, hid_t type, size_t rows, size_t cols,
                 const void *data)
{
    const size_t shape[2] = {rows, cols};
    return dem_h5_write_nd(h, name, type, cols ? 2 : 1, shape, data);
}

/* Whether dataset d keeps its data outside the file: in external raw files (H5Pset_external)
 * or mapped from other files (a virtual dataset). Read, they name what is read from the host:
 * any file, a FIFO on which the read blocks forever. */
static int is_elsewhere(hid_t d)
{
    hid_t dcpl = H5Dget_create_plist(d);
    const int out =
        dcpl < 0 || H5Pget_external_count(dcpl) != 0 || H5Pget_layout(dcpl) == H5D_VIRTUAL;
    if (dcpl >= 0)
        H5Pclose(dcpl);
    return out;
}

/* Opens dataset name and reads its shape; the caller closes the returned id (or gets < 0
 * after the failure was recorded). */
static hid_t open_dataset(struct dem_h5 *h, const char *name, hsize_t dims[2], int *rank)
{
    if (h->failed)
        return -1;
    if (H5Lexists(h->file, name, h->lapl) <= 0) {
        dem_h5_fail(h, "no dataset '%s'", name);
        return -1;
    }
    hid_t d = H5Dopen2(h->file, name, h->lapl);
    hid_t space = d >= 0 ? H5Dget_space(d) : -1;
    /* HDF5 writes as many dimensions as the dataset has (up to 32): never into dims[2] */
    hsize_t all[H5S_MAX_RANK] = {0};
    const int ndims = space >= 0 ? H5Sget_simple_extent_ndims(space) : -1;
    *rank = ndims >= 0 && ndims <= H5S_MAX_RANK ? H5Sget_simple_extent_dims(space, all, NULL) : -1;
    dims[0] = all[0];
    dims[1] = all[1];
    if (space >= 0)
        H5Sclose(space);
    if (d < 0) {
        dem_h5_fail(h, "cannot open dataset '%s'", name);
    } else if (is_elsewhere(d)) {
        H5Dclose(d);
        d = -1;
        dem_h5_fail(h, "dataset '%s' keeps its data in other files", name);
    }
    return d;
}

int dem_h5_rows(struct dem_h5 *h, const char *name, size_t *rows)
{
    hsize_t dims[2];
    int rank;
    hid_t d = open_dataset(h, name, dims, &rank);
    if (d < 0)
        return DEM_EFORMAT;
    H5Dclose(d);
    if (rank < 1 || rank > 2)
        return dem_h5_fail(h, "dataset '%s' has rank %d", name, rank);
    *rows = (size_t)dims[0];
    return DEM_OK;
}

/* The bytes a dataset's data takes in the file, and whether it passes through filters
 * (compression: then it may take fewer than its size). */
static void storage_of(hid_t d, hsize_t *bytes, int *is_filtered)
{
    *bytes = H5Dget_storage_size(d);
    hid_t dcpl = H5Dget_create_plist(d);
    *is_filtered = dcpl >= 0 && H5Pget_nfilters(dcpl) > 0;
    if (dcpl >= 0)
        H5Pclose(dcpl);
}

/* The chunks of a chunked dataset of the given rank and dims (its whole extent), and how many
 * of them are in the file (0 if that cannot be told). A compressed dataset may take fewer
 * bytes than its size, but each of its chunks must be written: one that is not reads as the
 * fill value, so a file of one compressed chunk could say it holds 10^7 disks. */
static void chunks_of(hid_t d, int rank, const hsize_t *dims, hsize_t *chunks, hsize_t *in_file)
{
    *chunks = 0;
    *in_file = 0;
    hsize_t cdims[2] = {0, 0};
    hid_t dcpl = H5Dget_create_plist(d);
    const int is_chunked =
        dcpl >= 0 && H5Pget_layout(dcpl) == H5D_CHUNKED && H5Pget_chunk(dcpl, rank, cdims) == rank;
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (!is_chunked)
        return;
    hsize_t count = 1;
    for (int k = 0; k < rank; k++) /* the dims are the caller's (at most 8 x 10^7 elements) */
        count *= cdims[k] ? (dims[k] + cdims[k] - 1) / cdims[k] : 0;
    *chunks = count;
    hid_t space = H5Dget_space(d); /* HDF5 1.10.8 does not take H5S_ALL here */
    if (space < 0 || H5Dget_num_chunks(d, space, in_file) < 0)
        *in_file = 0;
    if (space >= 0)
        H5Sclose(space);
}

int dem_h5_check_dataset(struct dem_h5 *h, const char *name, H5T_class_t cls, size_t rows,
                         size_t cols)
{
    hsize_t dims[2];
    int rank;
    hid_t d = open_dataset(h, name, dims, &rank);
    if (d < 0)
        return DEM_EFORMAT;
    hid_t type = H5Dget_type(d);
    const H5T_class_t got = type >= 0 ? H5Tget_class(type) : H5T_NO_CLASS;
    const size_t elem = type >= 0 ? H5Tget_size(type) : 0;
    if (type >= 0)
        H5Tclose(type);
    hsize_t stored;
    int is_filtered;
    storage_of(d, &stored, &is_filtered);
    const int want_rank = cols ? 2 : 1;
    const int is_shape = rank == want_rank && dims[0] == rows && (!cols || dims[1] == cols);
    /* filters need chunks: a filtered dataset of the right shape has all of them written */
    hsize_t chunks = 0, chunks_in_file = 0;
    if (is_shape && is_filtered)
        chunks_of(d, want_rank, dims, &chunks, &chunks_in_file);
    H5Dclose(d);
    if (!is_shape)
        return dem_h5_fail(h, "dataset '%s' is %llu x %llu (rank %d), not %zu x %zu", name,
                           (unsigned long long)dims[0],
                           (unsigned long long)(rank > 1 ? dims[1] : 1), rank, rows,
                           cols ? cols : 1);
    if (got != cls)
        return dem_h5_fail(h, "dataset '%s' does not hold %s", name,
                           cls == H5T_FLOAT ? "floating-point numbers" : "integers");
    /* at most 8 x 10^7 elements (rows is bounded by the caller): no overflow */
    const hsize_t bytes = (hsize_t)rows * (cols ? cols : 1) * elem;
    if (bytes && (is_filtered ? stored == 0 : stored < bytes))
        return dem_h5_fail(h, "dataset '%s' has %llu bytes of data in the file for its %llu", name,
                           (unsigned long long)stored, (unsigned long long)bytes);
    if (bytes && is_filtered && chunks_in_file < chunks)
        return dem_h5_fail(h, "dataset '%s' has %llu of its %llu compressed chunks in the file",
                           name, (unsigned long long)chunks_in_file, (unsigned long long)chunks);
    return DEM_OK;
}

int dem_h5_read(struct dem_h5 *h, const char *name, hid_t type, size_t rows, size_t cols,
                void *data)
{
    hsize_t dims[2];
    int rank;
    hid_t d = open_dataset(h, name, dims, &rank);
    if (d < 0)
        return DEM_EFORMAT;
    int ok = rank == (cols ? 2 : 1) && dims[0] == rows && (!cols || dims[1] == cols);
    if (ok && rows)
        ok = H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
    H5Dclose(d);
    if (!ok)
        return dem_h5_fail(h, "dataset '%s' is not %zu x %zu of the expected type", name, rows,
                           cols ? cols : 1);
    return DEM_OK;
}

int dem_h5_read_rows(struct dem_h5 *h, const char *name, hid_t type, size_t row0, size_t n_rows,
                     size_t row_size, void *data)
{
    if (h->failed)
        return DEM_EFORMAT;
    if (H5Lexists(h->file, name, h->lapl) <= 0)
        return dem_h5_fail(h, "no dataset '%s'", name);
    hid_t d = H5Dopen2(h->file, name, h->lapl);
    if (d >= 0 && is_elsewhere(d)) {
        H5Dclose(d);
        return dem_h5_fail(h, "dataset '%s' keeps its data in other files", name);
    }
    hid_t space = d >= 0 ? H5Dget_space(d) : -1;
    hsize_t dims[8] = {0}, start[8] = {0}, count[8];
    int rank = space >= 0 ? H5Sget_simple_extent_ndims(space) : -1;
    int ok = rank >= 1 && rank <= 8 && H5Sget_simple_extent_dims(space, dims, NULL) == rank;
    hsize_t per_row = 1;
    for (int k = 1; ok && k < rank; k++)
        per_row *= dims[k];
    ok = ok && per_row == row_size && row0 + n_rows <= dims[0];
    hid_t mem = -1;
    if (ok && n_rows) {
        for (int k = 0; k < rank; k++)
            count[k] = dims[k];
        start[0] = row0;
        count[0] = n_rows;
        const hsize_t total = (hsize_t)n_rows * per_row;
        mem = H5Screate_simple(1, &total, NULL);
        ok = mem >= 0 &&
             H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, count, NULL) >= 0 &&
             H5Dread(d, type, mem, space, H5P_DEFAULT, data) >= 0;
    }
    if (mem >= 0)
        H5Sclose(mem);
    if (space >= 0)
        H5Sclose(space);
    if (d >= 0)
        H5Dclose(d);
    if (!ok)
        return dem_h5_fail(h, "cannot read rows %zu to %zu (of %zu values each) of dataset '%s'",
                           row0, row0 + n_rows, row_size, name);
    return DEM_OK;
}

static int attr_write(struct dem_h5 *h, const char *obj, const char *name, hid_t type, hid_t space,
                      const void *v)
{
    if (h->failed)
        return DEM_EFORMAT;
    hid_t a = space >= 0 ? H5Acreate_by_name(h->file, obj, name, type, space, H5P_DEFAULT,
                                             H5P_DEFAULT, H5P_DEFAULT)
                         : -1;
    herr_t st = a >= 0 ? H5Awrite(a, type, v) : -1;
    if (a >= 0 && H5Aclose(a) < 0)
        st = -1;
    return st < 0 ? dem_h5_fail(h, "cannot write attribute '%s' of '%s'", name, obj) : DEM_OK;
}

int dem_h5_attr_doubles(struct dem_h5 *h, const char *obj, const char *name, const double *v,
                        size_t n)
{
    hsize_t dims[1] = {n};
    hid_t space = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, dims, NULL);
    int rc = attr_write(h, obj, name, H5T_NATIVE_DOUBLE, space, v);
    if (space >= 0)
        H5Sclose(space);
    return rc;
}

int dem_h5_attr_ints(struct dem_h5 *h, const char *obj, const char *name, const int32_t *v,
                     size_t n)
{
    hsize_t dims[1] = {n};
    hid_t space = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, dims, NULL);
    int rc = attr_write(h, obj, name, H5T_NATIVE_INT32, space, v);
    if (space >= 0)
        H5Sclose(space);
    return rc;
}

int dem_h5_attr_strings(struct dem_h5 *h, const char *obj, const char *name, const char *const *v,
                        size_t n)
{
    size_t len = 1;
    for (size_t k = 0; k < n; k++)
        if (strlen(v[k]) + 1 > len)
            len = strlen(v[k]) + 1;
    char *buf = calloc(n ? n : 1, len);
    hsize_t dims[1] = {n};
    hid_t type = H5Tcopy(H5T_C_S1);
    hid_t space = H5Screate_simple(1, dims, NULL);
    int rc;
    if (!buf || type < 0 || H5Tset_size(type, len) < 0) {
        rc = dem_h5_fail(h, "cannot make a string type");
    } else {
        for (size_t k = 0; k < n; k++)
            memcpy(buf + k * len, v[k], strlen(v[k]));
        rc = attr_write(h, obj, name, type, space, buf);
    }
    free(buf);
    if (type >= 0)
        H5Tclose(type);
    if (space >= 0)
        H5Sclose(space);
    return rc;
}

int dem_h5_attr_double(struct dem_h5 *h, const char *obj, const char *name, double v)
{
    return dem_h5_attr_doubles(h, obj, name, &v, 1);
}

int dem_h5_attr_u64(struct dem_h5 *h, const char *obj, const char *name, uint64_t v)
{
    hid_t space = H5Screate(H5S_SCALAR);
    int rc = attr_write(h, obj, name, H5T_NATIVE_UINT64, space, &v);
    if (space >= 0)
        H5Sclose(space);
    return rc;
}

int dem_h5_attr_string(struct dem_h5 *h, const char *obj, const char *name, const char *v)
{
    hid_t type = H5Tcopy(H5T_C_S1);
    hid_t space = H5Screate(H5S_SCALAR);
    int rc = (type >= 0 && H5Tset_size(type, strlen(v) + 1) >= 0)
                 ? attr_write(h, obj, name, type, space, v)
                 : dem_h5_fail(h, "cannot make a string type");
    if (type >= 0)
        H5Tclose(type);
    if (space >= 0)
        H5Sclose(space);
    return rc;
}

int dem_h5_has_attr(struct dem_h5 *h, const char *obj, const char *name)
{
    return !h->failed && H5Aexists_by_name(h->file, obj, name, h->lapl) > 0;
}

static int attr_read(struct dem_h5 *h, const char *obj, const char *name, hid_t type, size_t n,
                     void *v)
{
    if (h->failed)
        return DEM_EFORMAT;
    if (H5Aexists_by_name(h->file, obj, name, h->lapl) <= 0)
        return dem_h5_fail(h, "no attribute '%s' on '%s'", name, obj);
    hid_t a = H5Aopen_by_name(h->file, obj, name, H5P_DEFAULT, h->lapl);
    hid_t space = a >= 0 ? H5Aget_space(a) : -1;
    hssize_t count = space >= 0 ? H5Sget_simple_extent_npoints(space) : -1;
    int ok = count == (hssize_t)n && H5Aread(a, type, v) >= 0;
    if (space >= 0)
        H5Sclose(space);
    if (a >= 0)
        H5Aclose(a);
    return ok ? DEM_OK : dem_h5_fail(h, "attribute '%s' of '%s' is not %zu numbers", name, obj, n);
}

int dem_h5_get_doubles(struct dem_h5 *h, const char *obj, const char *name, double *v, size_t n)
{
    return attr_read(h, obj, name, H5T_NATIVE_DOUBLE, n, v);
}

int dem_h5_get_double(struct dem_h5 *h, const char *obj, const char *name, double *v)
{
    return attr_read(h, obj, name, H5T_NATIVE_DOUBLE, 1, v);
}

int dem_h5_get_u64(struct dem_h5 *h, const char *obj, const char *name, uint64_t *v)
{
    return attr_read(h, obj, name, H5T_NATIVE_UINT64, 1, v);
}

int dem_h5_get_string(struct dem_h5 *h, const char *obj, const char *name, char *v, size_t size)
{
    if (h->failed)
        return DEM_EFORMAT;
    if (H5Aexists_by_name(h->file, obj, name, h->lapl) <= 0)
        return dem_h5_fail(h, "no attribute '%s' on '%s'", name, obj);
    hid_t a = H5Aopen_by_name(h->file, obj, name, H5P_DEFAULT, h->lapl);
    hid_t ftype = a >= 0 ? H5Aget_type(a) : -1;
    size_t len = ftype >= 0 ? H5Tget_size(ftype) : 0;
    int ok = ftype >= 0 && H5Tget_class(ftype) == H5T_STRING && !H5Tis_variable_str(ftype) &&
             len > 0 && len <= size;
    /* read with one byte more than the file's type: a null-padded string (h5py's np.bytes_)
     * has no terminator of its own */
    char *buf = ok ? malloc(len + 1) : NULL;
    if (buf) {
        hid_t mtype = H5Tcopy(H5T_C_S1);
        ok = mtype >= 0 && H5Tset_size(mtype, len + 1) >= 0 && H5Aread(a, mtype, buf) >= 0;
        if (mtype >= 0)
            H5Tclose(mtype);
        buf[len] = '\0';
        ok = ok && strlen(buf) < size;
        if (ok)
            memcpy(v, buf, strlen(buf) + 1);
    }
    ok = ok && buf;
    free(buf);
    if (ftype >= 0)
        H5Tclose(ftype);
    if (a >= 0)
        H5Aclose(a);
    return ok ? DEM_OK : dem_h5_fail(h, "attribute '%s' of '%s' is not a short string", name, obj);
}
