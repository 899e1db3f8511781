/* file.c - the one way the engine makes a file durable.
 *
 * Write-new-then-rename (redis rdbSave, git lockfiles): the caller writes everything to
 * X.tmp; here we flush, fsync and close it, rename it over X, and fsync the directory so the
 * rename itself survives a power loss. A reader sees either the old X or the complete new one,
 * never a mixture. On any failure the temporary file is removed and X is untouched. And the
 * one way it names a file: a path that does not fit its buffer is an error, never cut short.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "dem_io.h"

static int fsync_parent_dir(const char *path)
{
    char dir[PATH_MAX];
    const char *slash = strrchr(path, '/');
    if (!slash) {
        strcpy(dir, ".");
    } else if (slash == path) {
        strcpy(dir, "/");
    } else {
        size_t len = (size_t)(slash - path);
        if (len >= sizeof dir)
            return -ENAMETOOLONG;
        memcpy(dir, path, len);
        dir[len] = '\0';
    }
    int fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd < 0)
        return -errno;
    int rc = fsync(fd) ? -errno : 0;
    if (close(fd) && rc == 0)
        rc = -errno;
    return rc;
}

/* The second half of every commit: the file is complete and fsynced; rename it over path and
 * fsync the directory. err/what describe a failure of the first half (err = 0: none). */
static int finish(int err, const char *what, const char *tmp_path, const char *path, char *errmsg,
                  size_t size)
{
    if (!err && rename(tmp_path, path)) {
        err = errno;
        what = "rename";
    }
    if (err) {
        snprintf(errmsg, size, "cannot %s '%.400s': %s", what, tmp_path, strerror(err));
        unlink(tmp_path);
        return DEM_EIO;
    }
    int rc = fsync_parent_dir(path);
    if (rc) {
        snprintf(errmsg, size, "cannot fsync the directory of '%.400s': %s", path, strerror(-rc));
        return DEM_EIO;
    }
    return DEM_OK;
}

int dem_file_commit(FILE *tmp_fp, const char *tmp_path, const char *path, char *errmsg,
                    size_t errmsg_size)
{
    const char *what = "write";
    int err = 0;
    if (fflush(tmp_fp)) {
        err = errno;
    } else if (fsync(fileno(tmp_fp))) {
        err = errno;
        what = "fsync";
    }
    if (fclose(tmp_fp) && !err) {
        err = errno;
        what = "close";
    }
    return finish(err, what, tmp_path, path, errmsg, errmsg_size);
}

int dem_file_commit_path(const char *tmp_path, const char *path, char *errmsg, size_t size)
{
    int fd = open(tmp_path, O_RDONLY);
    const char *what = "open";
    int err = fd < 0 ? errno : 0;
    if (!err && fsync(fd)) {
        err = errno;
        what = "fsync";
    }
    if (fd >= 0 && close(fd) && !err) {
        err = errno;
        what = "close";
    }
    return finish(err, what, tmp_path, path, errmsg, size);
}

int dem_file_is_hdf5(const char *path)
{
    static const unsigned char sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    unsigned char buf[8];
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return DEM_EIO;
    size_t got = fread(buf, 1, sizeof buf, fp);
    fclose(fp);
    return got == sizeof buf && memcmp(buf, sig, sizeof sig) == 0;
}

int dem_file_name(char *out, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    const int len = vsnprintf(out, size, fmt, ap);
    va_end(ap);
    if (len < 0 || (size_t)len >= size) {
        if (size)
            out[0] = '\0';
        return DEM_EINVAL;
    }
    return DEM_OK;
}
