/* jobdir.c - job directories under the jobs root (d->jobs_dir: STATE/jobs, or --jobs-root on a
 * shared filesystem), for every executor: made and opened from the root down with openat and
 * O_NOFOLLOW, so that a job directory swapped for a file or a symlink elsewhere fails its
 * attempt instead of being written through (daemon_trust.sh). It starts nothing and decides
 * nothing; the root itself was checked at start (main.c's trust rules). */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "demqd.h"
#include "fault.h"

static int too_long(struct demqd *d, const char *what)
{
    snprintf(d->errmsg, sizeof d->errmsg, "the path of %s is too long", what);
    return -ENAMETOOLONG;
}

static int cannot_open(struct demqd *d, const char *path, int err)
{
    snprintf(d->errmsg, sizeof d->errmsg, "cannot create '%.300s'%s: %s", path,
             err == ELOOP || err == ENOTDIR ? " (not a directory, or a symlink)" : "",
             strerror(err));
    return -err;
}

/* openat(at, name) as a directory that is not a symlink, made first if missing (0755) */
static int open_subdir(struct demqd *d, int at, const char *name, const char *path)
{
    int err = DEMQ_FAULT_POINT("exec.mkdir");
    if (!err && mkdirat(at, name, 0755) && errno != EEXIST)
        err = errno;
    int fd = err ? -1 : openat(at, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    return fd >= 0 ? fd : cannot_open(d, path, err ? err : errno);
}

/* the jobs root, opened by its path (not a symlink: it was checked at start, and a swap since
 * is refused), and JOBS/KEY in it */
static int open_job(struct demqd *d, const char *key, int is_made, char *dir, size_t n_dir)
{
    if (demq_path_join(dir, n_dir, d->jobs_dir, key))
        return too_long(d, "a job directory");
    int rfd = open(d->jobs_dir, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (rfd < 0)
        return cannot_open(d, d->jobs_dir, errno);
    int kfd = is_made ? open_subdir(d, rfd, key, dir)
                      : openat(rfd, key, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (kfd < 0 && !is_made)
        kfd = -errno;
    close(rfd);
    return kfd;
}

static int open_log(struct demqd *d, int afd, const char *dir, int attempt_n)
{
    char name[64];
    if (demq_attempt_log_name(name, sizeof name, attempt_n))
        return too_long(d, "an attempt's log");
    int fd = openat(afd, strchr(name, '/') + 1,
                    O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) {
        fd = -errno;
        snprintf(d->errmsg, sizeof d->errmsg, "cannot open '%.300s/%s': %s", dir, name,
                 strerror(errno));
    }
    return fd;
}

int demqd_jobdir_make(struct demqd *d, const char *key, int log_attempt_n, char *dir, size_t n_dir)
{
    int kfd = open_job(d, key, 1, dir, n_dir);
    if (kfd < 0)
        return kfd;
    int afd = open_subdir(d, kfd, DEMQ_JOB_ATTEMPTS, dir);
    close(kfd);
    if (afd < 0)
        return afd;
    int fd = log_attempt_n > 0 ? open_log(d, afd, dir, log_attempt_n) : 0;
    close(afd);
    return fd;
}

/* openat(fd, name, flags) and close(fd): the new descriptor or -errno */
static int open_in(int fd, const char *name, int flags)
{
    int nfd = openat(fd, name, flags | O_NOFOLLOW | O_CLOEXEC), err = errno;
    close(fd);
    return nfd >= 0 ? nfd : -err;
}

int demqd_jobdir_open(struct demqd *d, const char *key, const char *name)
{
    char dir[PATH_MAX], sub[256];
    int fd = open_job(d, key, 0, dir, sizeof dir);
    const char *slash = strchr(name, '/');
    if (fd >= 0 && slash) {
        if (snprintf(sub, sizeof sub, "%.*s", (int)(slash - name), name) >= (int)sizeof sub) {
            close(fd);
            return -ENAMETOOLONG;
        }
        fd = open_in(fd, sub, O_RDONLY | O_DIRECTORY);
        name = slash + 1;
    }
    return fd < 0 ? fd : open_in(fd, name, O_RDONLY);
}

static long long newest_checkpoint(const char *job_dir)
{
    char path[PATH_MAX];
    DIR *dir =
        demq_path_join(path, sizeof path, job_dir, DEMQ_JOB_CHECKPOINTS) ? NULL : opendir(path);
    long long best = -1;
    struct dirent *e;
    while (dir && (e = readdir(dir))) {
        uint64_t step;
        if (demq_checkpoint_step(e->d_name, &step) && (long long)step > best)
            best = (long long)step;
    }
    if (dir)
        closedir(dir);
    return best;
}

/* the jam checkpoint's DEM step, from its user block (not followed if a symlink); -1 if none */
static long long jam_checkpoint_step(const char *job_dir)
{
    char path[PATH_MAX], ub[DEMQ_CKPT_USERBLOCK];
    int fd = demq_path_join(path, sizeof path, job_dir, DEMQ_JOB_JAM_CHECKPOINT)
                 ? -1
                 : open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return -1;
    struct stat st;
    ssize_t got = fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? pread(fd, ub, sizeof ub, 0) : -1;
    close(fd);
    uint64_t step;
    if (got <= 0 || !demq_ckpt_userblock_jam_step(ub, (size_t)got, &step) || step > LLONG_MAX)
        return -1;
    return (long long)step;
}

struct demqd_resume demqd_jobdir_resume_point(const char *job_dir)
{
    struct demqd_resume r = {newest_checkpoint(job_dir), -1};
    if (r.step < 0)
        r.jam_step = jam_checkpoint_step(job_dir);
    return r;
}

struct demqd_resume demqd_jobdir_resume_of(struct demqd *d, const char *key)
{
    char dir[PATH_MAX];
    if (demq_path_join(dir, sizeof dir, d->jobs_dir, key))
        return (struct demqd_resume){-1, -1};
    return demqd_jobdir_resume_point(dir);
}

/* name under dirfd and everything in it; a symlink is removed, never followed */
static int remove_tree(int dirfd, const char *name, int depth)
{
    if (!unlinkat(dirfd, name, 0) || errno == ENOENT)
        return 0;
    if ((errno != EISDIR && errno != EPERM) || depth > 32)
        return -errno;
    int fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    DIR *dir = fd < 0 ? NULL : fdopendir(fd);
    if (!dir) {
        int err = -errno;
        if (fd >= 0)
            close(fd);
        return err;
    }
    int rc = 0;
    for (struct dirent *e; !rc && (e = readdir(dir));)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            rc = remove_tree(fd, e->d_name, depth + 1);
    closedir(dir);
    return rc ? rc : unlinkat(dirfd, name, AT_REMOVEDIR) ? -errno : 0;
}

int demqd_jobdir_purge(struct demqd *d, const char *key)
{
    char trash[DEMQ_KEY_LEN + 16];
    snprintf(trash, sizeof trash, ".purge-%s", key);
    /* as open_job: from the jobs root down, never through a link */
    int jfd = open(d->jobs_dir, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC), rc = 0;
    if (jfd < 0)
        rc = errno == ENOENT ? 1 : -errno;
    if (!rc)
        rc = remove_tree(jfd, trash, 0); /* left by a purge that failed half-way */
    if (!rc && renameat(jfd, key, jfd, trash))
        rc = errno == ENOENT ? 1 : -errno;
    if (!rc)
        rc = remove_tree(jfd, trash, 0);
    if (jfd >= 0)
        close(jfd);
    if (rc < 0)
        snprintf(d->errmsg, sizeof d->errmsg, "cannot delete '%.300s/%s': %s", d->jobs_dir, key,
                 strerror(-rc));
    return rc < 0 ? rc : 0;
}
