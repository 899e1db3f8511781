/* dem_h5.h - the few HDF5 operations the engine's file formats need, with the engine's error
 * convention (0 or a negative DEM_E* code, message into a caller's buffer), for the layers that
 * write HDF5 (io, analysis, job); not in dem.h, since it needs hdf5.h. Objects are created
 * without modification times, so the same content always gives the same bytes. */
#ifndef DEM_H5_H
#define DEM_H5_H

#include <hdf5.h>
#include <stddef.h>
#include <stdint.h>

struct dem_h5 {
    hid_t file;
    /* opened: the access properties of every link and object read, which refuse to follow an
     * external link (to another file, which may be a FIFO: the open would block) */
    hid_t lapl;
    char *errmsg;
    size_t errmsg_size;
    const char *path;
    int failed;       /* once set, every further call does nothing and returns the first error */
    int in_memory;    /* created: built in memory, written to path by dem_h5_close() */
    size_t userblock; /* bytes before the HDF5 data (0 or a power of two >= 512) */
    /* called by dem_h5_close() on the finished file (user block, zeroed, then the HDF5 data)
     * before it is written, e.g. to fill the user block with a checksum of the rest */
    void (*fill)(unsigned char *image, size_t size, void *ctx);
    void *fill_ctx;
    /* the failure points of its write in a fault build: FAULT.write, .fsync, .close
     * (dem_file_fault; NULL: none) */
    const char *fault;
    int is_stream; /* path is a character device or a FIFO: written in place, not fsync'ed */
};

/* A new file is built in memory (HDF5's core driver, no backing store) and only written, by
 * plain write() calls, fsync'ed, in dem_h5_close(): a full disk or an I/O error is then an error
 * of ours, with the file left closed. (HDF5 1.10 cannot close a file whose flush failed, and
 * crashes at exit trying again.) */
int dem_h5_create(struct dem_h5 *h, const char *path, char *errmsg, size_t size);
/* with a user block of that many bytes (a power of two >= 512) before the HDF5 data; the
 * in-memory image grows in steps of size_hint (the expected size: one allocation) */
int dem_h5_create_userblock(struct dem_h5 *h, const char *path, size_t userblock, size_t size_hint,
                            char *errmsg, size_t size);
/* Opens a file for reading: only a regular file with data (dem_file_open_input) is opened. */
int dem_h5_open(struct dem_h5 *h, const char *path, char *errmsg, size_t size);
int dem_h5_close(struct dem_h5 *h);

int dem_h5_group(struct dem_h5 *h, const char *name);
/* rank-1 (cols = 0) or rank-2 (rows x cols) datasets */
int dem_h5_write(struct dem_h5 *h, const char *name, hid_t type, size_t rows, size_t cols,
                 const void *data);
/* any rank (1 to 8), shape[0..rank-1] */
int dem_h5_write_nd(struct dem_h5 *h, const char *name, hid_t type, int rank, const size_t *shape,
                    const void *data);
int dem_h5_read(struct dem_h5 *h, const char *name, hid_t type, size_t rows, size_t cols,
                void *data);
/* the number of rows of a dataset, or a negative code */
int dem_h5_rows(struct dem_h5 *h, const char *name, size_t *rows);
/* Before anything is allocated for it: the dataset exists, is rows x cols (cols 0: rank 1)
 * of numbers of the class cls (H5T_INTEGER or H5T_FLOAT), and its data is in the file (a
 * dataset that was declared but never written, or whose chunks are missing, would read as
 * its fill value whatever its size). DEM_EFORMAT with the reason otherwise. */
int dem_h5_check_dataset(struct dem_h5 *h, const char *name, H5T_class_t cls, size_t rows,
                         size_t cols);
/* rows [row0, row0 + n_rows) along the first dimension of a dataset of any rank whose other
 * dimensions hold row_size elements each (e.g. one frame of a T x N x 2 position array:
 * row_size = 2 N); DEM_EFORMAT if the shape does not match */
int dem_h5_read_rows(struct dem_h5 *h, const char *name, hid_t type, size_t row0, size_t n_rows,
                     size_t row_size, void *data);

int dem_h5_attr_double(struct dem_h5 *h, const char *obj, const char *name, double v);
int dem_h5_attr_doubles(struct dem_h5 *h, const char *obj, const char *name, const double *v,
                        size_t n);
int dem_h5_attr_ints(struct dem_h5 *h, const char *obj, const char *name, const int32_t *v,
                     size_t n);
/* a 1-D array of fixed-length strings */
int dem_h5_attr_strings(struct dem_h5 *h, const char *obj, const char *name, const char *const *v,
                        size_t n);
int dem_h5_attr_u64(struct dem_h5 *h, const char *obj, const char *name, uint64_t v);
int dem_h5_attr_string(struct dem_h5 *h, const char *obj, const char *name, const char *v);
int dem_h5_get_double(struct dem_h5 *h, const char *obj, const char *name, double *v);
int dem_h5_get_doubles(struct dem_h5 *h, const char *obj, const char *name, double *v, size_t n);
int dem_h5_get_u64(struct dem_h5 *h, const char *obj, const char *name, uint64_t *v);
int dem_h5_get_string(struct dem_h5 *h, const char *obj, const char *name, char *v, size_t size);
int dem_h5_has_attr(struct dem_h5 *h, const char *obj, const char *name);

#endif
