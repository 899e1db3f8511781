/* test_h5.c - the HDF5 helpers of the engine's files (io/h5.c, dem_h5.h): what is written reads
 * back (datasets of rank 1 to 3, rows of a frame array, attributes of every kind); a file is
 * built in memory and exists only once closed; a user block is filled before the write; the
 * same content gives the same bytes; and errors are values: the first failure is kept, with a
 * message naming the file and the object, and every later call does nothing. A file read
 * names no other file (external links, external raw data, virtual datasets: a FIFO among them
 * would block the read forever), and a compressed dataset has all its chunks in the file. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "dem.h"
#include "dem_h5.h"

static char root[64];

static void path_in(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", root, name);
}

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* One file with one of everything; 0 or the first error. */
static int write_sample(const char *path, char *msg, size_t n_msg)
{
    struct dem_h5 h;
    int rc = dem_h5_create(&h, path, msg, n_msg);
    if (rc)
        return rc;
    const double x[5] = {1.5, -2.25, 3e300, 0.0, -0.0};
    const uint32_t m[2][3] = {{1, 2, 3}, {4, 5, 4000000000u}};
    double pos[3][4][2];
    for (int t = 0; t < 3; t++)
        for (int i = 0; i < 4; i++)
            for (int c = 0; c < 2; c++)
                pos[t][i][c] = 100.0 * t + 10.0 * i + c;
    const size_t shape[3] = {3, 4, 2};
    const int32_t ints[3] = {-1, 0, 7};
    const char *const words[2] = {"none", "periodic"};
    dem_h5_group(&h, "/g");
    dem_h5_group(&h, "/g/sub");
    dem_h5_write(&h, "/g/x", H5T_NATIVE_DOUBLE, 5, 0, x);
    dem_h5_write(&h, "/g/m", H5T_NATIVE_UINT32, 2, 3, m);
    dem_h5_write_nd(&h, "/g/sub/pos", H5T_NATIVE_DOUBLE, 3, shape, pos);
    dem_h5_attr_double(&h, "/g", "d", 0.1);
    dem_h5_attr_doubles(&h, "/g", "ds", x, 5);
    dem_h5_attr_ints(&h, "/g", "is", ints, 3);
    dem_h5_attr_strings(&h, "/g", "words", words, 2);
    dem_h5_attr_u64(&h, "/", "big", 18446744073709551615ull);
    dem_h5_attr_string(&h, "/", "name", "demq");
    return dem_h5_close(&h);
}

static void test_round_trip(void)
{
    char path[128], msg[512] = "";
    path_in(path, sizeof path, "sample.h5");
    CHECK(write_sample(path, msg, sizeof msg) == DEM_OK);
    struct dem_h5 h;
    CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
    double x[5], d = 0, ds[5], pos[2 * 4];
    uint32_t m[6];
    uint64_t big = 0;
    char name[16], small[3];
    size_t rows = 0;
    CHECK(dem_h5_read(&h, "/g/x", H5T_NATIVE_DOUBLE, 5, 0, x) == DEM_OK);
    CHECK(x[0] == 1.5 && x[1] == -2.25 && x[2] == 3e300 && x[3] == 0.0 && x[4] == 0.0);
    CHECK(dem_h5_read(&h, "/g/m", H5T_NATIVE_UINT32, 2, 3, m) == DEM_OK);
    CHECK(m[2] == 3 && m[5] == 4000000000u);
    CHECK(dem_h5_rows(&h, "/g/m", &rows) == DEM_OK && rows == 2);
    CHECK(dem_h5_read_rows(&h, "/g/sub/pos", H5T_NATIVE_DOUBLE, 2, 1, 8, pos) == DEM_OK);
    CHECK(pos[0] == 200.0 && pos[7] == 231.0);
    CHECK(dem_h5_get_double(&h, "/g", "d", &d) == DEM_OK && d == 0.1);
    CHECK(dem_h5_get_doubles(&h, "/g", "ds", ds, 5) == DEM_OK && ds[2] == 3e300);
    CHECK(dem_h5_get_u64(&h, "/", "big", &big) == DEM_OK && big == 18446744073709551615ull);
    CHECK(dem_h5_get_string(&h, "/", "name", name, sizeof name) == DEM_OK);
    CHECK(strcmp(name, "demq") == 0);
    CHECK(dem_h5_has_attr(&h, "/g", "words") == 1 && dem_h5_has_attr(&h, "/g", "nope") == 0);
    /* a string longer than the buffer is an error, not a truncated value */
    CHECK(dem_h5_get_string(&h, "/", "name", small, sizeof small) != DEM_OK);
    CHECK(dem_h5_close(&h) != DEM_OK); /* the failure stays the file's */
    NOTE("a string too long for its buffer: %s", msg);
}

static void test_errors(void)
{
    char path[128], msg[512] = "";
    path_in(path, sizeof path, "sample.h5");
    struct dem_h5 h;
    double x[5];
    CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
    /* a missing dataset: a message naming the file and the object; then nothing happens */
    CHECK(dem_h5_read(&h, "/g/missing", H5T_NATIVE_DOUBLE, 5, 0, x) != DEM_OK);
    CHECK(h.failed && strstr(msg, path) && strstr(msg, "/g/missing"));
    NOTE("%s", msg);
    char first[512];
    snprintf(first, sizeof first, "%s", msg);
    CHECK(dem_h5_read(&h, "/g/x", H5T_NATIVE_DOUBLE, 5, 0, x) != DEM_OK);
    CHECK(strcmp(first, msg) == 0);
    dem_h5_close(&h);

    /* the wrong shape; rows of a dataset of rank 3 (rank 1 or 2 only) */
    size_t rows;
    CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
    CHECK(dem_h5_read(&h, "/g/x", H5T_NATIVE_DOUBLE, 4, 0, x) == DEM_EFORMAT);
    dem_h5_close(&h);
    CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
    CHECK(dem_h5_rows(&h, "/g/sub/pos", &rows) == DEM_EFORMAT && strstr(msg, "rank 3"));
    dem_h5_close(&h);

    /* no file, not an HDF5 file */
    char other[128];
    path_in(other, sizeof other, "missing.h5");
    CHECK(dem_h5_open(&h, other, msg, sizeof msg) != DEM_OK && strstr(msg, "missing.h5"));
    path_in(other, sizeof other, "text.h5");
    FILE *fp = fopen(other, "w");
    if (fp) {
        fputs("not HDF5\n", fp);
        fclose(fp);
    }
    CHECK(dem_h5_open(&h, other, msg, sizeof msg) == DEM_EFORMAT && strstr(msg, "not an HDF5"));

    /* built in memory: nothing on disk before the close; a directory that is not there makes
     * the close fail, and leaves no file */
    path_in(other, sizeof other, "later.h5");
    CHECK(dem_h5_create(&h, other, msg, sizeof msg) == DEM_OK);
    dem_h5_attr_u64(&h, "/", "n", 1);
    CHECK(!exists(other));
    CHECK(dem_h5_close(&h) == DEM_OK && exists(other));
    path_in(other, sizeof other, "nodir/x.h5");
    CHECK(dem_h5_create(&h, other, msg, sizeof msg) == DEM_OK);
    dem_h5_attr_u64(&h, "/", "n", 1);
    CHECK(dem_h5_close(&h) == DEM_EIO && !exists(other));
    NOTE("%s", msg);
}

static void fill(unsigned char *image, size_t size, void *ctx)
{
    (void)size;
    memcpy(image, ctx, strlen(ctx));
}

static void test_userblock_and_bytes(void)
{
    char a[128], b[128], msg[512];
    path_in(a, sizeof a, "ub.h5");
    struct dem_h5 h;
    char mark[] = "a user block of 512 bytes\n";
    CHECK(dem_h5_create_userblock(&h, a, 512, 1 << 16, msg, sizeof msg) == DEM_OK);
    h.fill = fill;
    h.fill_ctx = mark;
    dem_h5_attr_string(&h, "/", "what", "ub");
    CHECK(dem_h5_close(&h) == DEM_OK);
    char head[32] = "";
    FILE *fp = fopen(a, "rb");
    CHECK(fp && fread(head, 1, strlen(mark), fp) == strlen(mark));
    if (fp)
        fclose(fp);
    CHECK(memcmp(head, mark, strlen(mark)) == 0);
    char what[8];
    CHECK(dem_h5_open(&h, a, msg, sizeof msg) == DEM_OK);
    CHECK(dem_h5_get_string(&h, "/", "what", what, sizeof what) == DEM_OK && !strcmp(what, "ub"));
    dem_h5_close(&h);

    /* no modification times: the same content twice is the same bytes */
    path_in(a, sizeof a, "same1.h5");
    path_in(b, sizeof b, "same2.h5");
    CHECK(write_sample(a, msg, sizeof msg) == DEM_OK);
    sleep(1); /* a second later: any time stamp in the file would differ */
    CHECK(write_sample(b, msg, sizeof msg) == DEM_OK);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", a, b);
    CHECK(system(cmd) == 0);
}

/* A file by HDF5's own calls: /full (100 x 2 doubles, compressed in chunks of 10 rows, all
 * written), /sparse (the same with only the first chunk written), and /elink, /external,
 * /virtual, which name a FIFO no process writes. */
static void write_elsewhere(const char *path, const char *fifo)
{
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hsize_t dims[2] = {100, 2}, chunk[2] = {10, 2}, start[2] = {0, 0};
    double v[200];
    for (int k = 0; k < 200; k++)
        v[k] = 0.5 * k;
    hid_t space = H5Screate_simple(2, dims, NULL), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    H5Pset_deflate(dcpl, 1);
    hid_t d = H5Dcreate2(f, "/full", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v);
    H5Dclose(d);
    d = H5Dcreate2(f, "/sparse", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    hid_t mem = H5Screate_simple(2, chunk, NULL);
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, chunk, NULL);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, v);
    H5Sselect_all(space);
    H5Sclose(mem);
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Lcreate_external(fifo, "/full", f, "/elink", H5P_DEFAULT, H5P_DEFAULT);
    dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_external(dcpl, fifo, 0, 200 * sizeof(double));
    d = H5Dcreate2(f, "/external", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dclose(d);
    H5Pclose(dcpl);
    dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_virtual(dcpl, space, fifo, "/full", space);
    d = H5Dcreate2(f, "/virtual", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(f);
}

static void test_elsewhere(void)
{
    char path[128], fifo[128], msg[512] = "";
    path_in(path, sizeof path, "elsewhere.h5");
    path_in(fifo, sizeof fifo, "nobody.fifo");
    CHECK(mkfifo(fifo, 0600) == 0);
    write_elsewhere(path, fifo);
    alarm(60); /* a read that blocks on the FIFO fails the test instead of hanging it */
    struct dem_h5 h;
    double v[200];
    CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
    CHECK(dem_h5_check_dataset(&h, "/full", H5T_FLOAT, 100, 2) == DEM_OK);
    CHECK(dem_h5_read(&h, "/full", H5T_NATIVE_DOUBLE, 100, 2, v) == DEM_OK && v[199] == 99.5);
    CHECK(dem_h5_check_dataset(&h, "/sparse", H5T_FLOAT, 100, 2) == DEM_EFORMAT);
    CHECK(strstr(msg, "'/sparse' has 1 of its 10 compressed chunks in the file") != NULL);
    NOTE("%s", msg);
    dem_h5_close(&h);
    static const char *const names[] = {"/elink", "/external", "/virtual"};
    for (int k = 0; k < 3; k++) {
        for (int how = 0; how < 3; how++) {
            CHECK(dem_h5_open(&h, path, msg, sizeof msg) == DEM_OK);
            const int rc = how == 0 ? dem_h5_check_dataset(&h, names[k], H5T_FLOAT, 100, 2)
                           : how == 1
                               ? dem_h5_read(&h, names[k], H5T_NATIVE_DOUBLE, 100, 2, v)
                               : dem_h5_read_rows(&h, names[k], H5T_NATIVE_DOUBLE, 0, 10, 2, v);
            CHECK(rc != DEM_OK && strstr(msg, names[k]));
            if (how == 0)
                NOTE("%s", msg);
            dem_h5_close(&h);
        }
    }
    alarm(0);
    remove(fifo);
}

int main(void)
{
    snprintf(root, sizeof root, "/tmp/dq.XXXXXX");
    if (!mkdtemp(root)) {
        perror("mkdtemp");
        return 1;
    }
    test_round_trip();
    test_errors();
    test_userblock_and_bytes();
    test_elsewhere();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (check_n_failed == 0 && system(cmd) != 0)
        printf("  could not remove '%s'\n", root);
    return CHECK_SUMMARY();
}
