/* file.c - the one way the engine makes a file durable, opens an input and names a file.
 *
 * Write-new-then-rename (redis rdbSave, git lockfiles): the caller writes everything to
 * X.tmp; here we flush, fsync and close it, rename it over X, and fsync the directory so the
 * rename itself survives a power loss. A reader sees either the old X or the complete new one,
 * never a mixture. On any failure the temporary file is removed and X is untouched. Only a
 * regular file (or a missing one) is replaced so: a character device or a FIFO named as an
 * output (/dev/stdout, /dev/full, a pipe to a reader) is written in place, and anything else
 * (a directory, a block device, a socket) is refused - none is ever replaced by a file.
 * An input is read only if it is a regular file with data: it is opened without blocking and
 * checked before a byte is read, so a FIFO, a device or /proc/self/mem is refused, not waited
 * on. A path that does not fit its buffer is an error, never cut short.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dem_io.h"
#include "fault.h"

int dem_file_fault(const char *prefix, const char *what)
{
#ifdef DEMQ_FAULTS
    char name[64];
    if (!prefix || snprintf(name, sizeof name, "%s.%s", prefix, what) >= (int)sizeof name)
        return 0;
    return DEMQ_FAULT_POINT(name);
#else
    (void)prefix;
    (void)what;
    return 0;
#endif
}

static int fsync_parent_dir(const char *path, const char *fault)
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
    const int err = dem_file_fault(fault, "dirsync");
    int rc = err ? -err : fsync(fd) ? -errno : 0;
    if (close(fd) && rc == 0)
        rc = -errno;
    return rc;
}

/* The second half of every commit: the file is complete and fsynced; rename it over path and
 * fsync the directory. err/what describe a failure of the first half (err = 0: none). */
static int finish(int err, const char *what, const char *tmp_path, const char *path,
                  const char *fault, char *errmsg, size_t size)
{
    if (!err && ((err = dem_file_fault(fault, "rename")) || rename(tmp_path, path))) {
        err = err ? err : errno;
        what = "rename";
    }
    if (err) {
        snprintf(errmsg, size, "cannot %s '%.400s': %s", what, tmp_path, strerror(err));
        unlink(tmp_path);
        return DEM_EIO;
    }
    int rc = fsync_parent_dir(path, fault);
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
    return finish(err, what, tmp_path, path, NULL, errmsg, errmsg_size);
}

int dem_file_commit_named(const char *tmp_path, const char *path, const char *fault, char *errmsg,
                          size_t size)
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
    return finish(err, what, tmp_path, path, fault, errmsg, size);
}

int dem_file_commit_path(const char *tmp_path, const char *path, char *errmsg, size_t size)
{
    return dem_file_commit_named(tmp_path, path, NULL, errmsg, size);
}

static const char *kind_of(mode_t mode)
{
    return S_ISDIR(mode)    ? "a directory"
           : S_ISBLK(mode)  ? "a block device"
           : S_ISSOCK(mode) ? "a socket"
           : S_ISCHR(mode)  ? "a character device"
           : S_ISFIFO(mode) ? "a FIFO"
                            : "not a regular file";
}

int dem_file_output_kind(const char *path, char *errmsg, size_t size)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        if (errno == ENOENT)
            return DEM_FILE_REPLACE;
        snprintf(errmsg, size, "cannot write '%.400s': %s", path, strerror(errno));
        return DEM_EIO;
    }
    if (S_ISREG(st.st_mode))
        return DEM_FILE_REPLACE;
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))
        return DEM_FILE_STREAM;
    snprintf(errmsg, size, "cannot write '%.400s': %s, which is never replaced by a file", path,
             kind_of(st.st_mode));
    return DEM_EIO;
}

int dem_file_open_stream(const char *path, char *errmsg, size_t size)
{
    /* without O_NONBLOCK, opening a FIFO nobody reads would wait for a reader forever */
    int fd = open(path, O_WRONLY | O_NONBLOCK | O_NOCTTY);
    struct stat st;
    if (fd < 0) {
        snprintf(errmsg, size, "cannot write '%.400s': %s", path,
                 errno == ENXIO ? "a FIFO that no process reads" : strerror(errno));
        return DEM_EIO;
    }
    const int flags = fcntl(fd, F_GETFL);
    if (fstat(fd, &st) != 0 || !(S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) || flags < 0 ||
        fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0) {
        snprintf(errmsg, size, "cannot write '%.400s' in place: not a character device or a FIFO",
                 path);
        close(fd);
        return DEM_EIO;
    }
    return fd;
}

int dem_file_close_stream(FILE *fp, const char *path, char *errmsg, size_t size)
{
    int err = fflush(fp) != 0 ? errno : ferror(fp) ? EIO : 0;
    if (fclose(fp) != 0 && !err)
        err = errno;
    if (err) {
        snprintf(errmsg, size, "cannot write '%.400s': %s", path, strerror(err));
        return DEM_EIO;
    }
    return DEM_OK;
}

int dem_file_open_input(const char *path, char *errmsg, size_t size)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0) {
        snprintf(errmsg, size, "cannot open '%.400s': %s", path, strerror(errno));
        if (fd >= 0)
            close(fd);
        return DEM_EIO;
    }
    if (!S_ISREG(st.st_mode)) {
        snprintf(errmsg, size, "cannot read '%.400s': %s, not a regular file", path,
                 kind_of(st.st_mode));
        close(fd);
        errno = S_ISDIR(st.st_mode) ? EISDIR : EINVAL; /* for callers that print errno */
        return DEM_EIO;
    }
    if (st.st_size == 0) { /* also what /proc and /sys report of their files */
        snprintf(errmsg, size, "'%.400s' is empty (size 0)", path);
        close(fd);
        return DEM_EFORMAT;
    }
    const int flags = fcntl(fd, F_GETFL);
    if (flags >= 0)
        fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    return fd;
}

int dem_file_check_input(const char *path, char *errmsg, size_t size)
{
    int fd = dem_file_open_input(path, errmsg, size);
    if (fd < 0)
        return fd;
    close(fd);
    return DEM_OK;
}

int dem_file_is_hdf5(const char *path)
{
    static const unsigned char sig[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
    unsigned char buf[8];
    char msg[8];
    int fd = dem_file_open_input(path, msg, sizeof msg);
    if (fd == DEM_EFORMAT)
        return 0; /* empty: no signature */
    if (fd < 0)
        return DEM_EIO;
    ssize_t got;
    do
        got = pread(fd, buf, sizeof buf, 0);
    while (got < 0 && errno == EINTR);
    close(fd);
    return got == (ssize_t)sizeof buf && memcmp(buf, sig, sizeof sig) == 0;
}

int dem_file_begin_state_write(struct dem_system *s, const char *path, char *tmp, size_t tmp_size)
{
    if (dem_file_name(tmp, tmp_size, "%s.tmp", path)) {
        snprintf(s->errmsg, sizeof s->errmsg, "path too long: '%.300s'", path);
        return DEM_EINVAL;
    }
    if (dem_system_check_state(s)) {
        char msg[sizeof s->errmsg];
        snprintf(msg, sizeof msg, "'%.200s' not written: %.290s", path, s->errmsg);
        memcpy(s->errmsg, msg, sizeof msg);
        return DEM_EINVAL;
    }
    return dem_file_output_kind(path, s->errmsg, sizeof s->errmsg);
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
