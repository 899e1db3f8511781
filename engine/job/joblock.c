/* joblock.c - the lock of a job directory: one engine at a time, also across the nodes of a
 * cluster that share the directory over NFS. It knows nothing of jobs, checkpoints or versions.
 *
 * The mechanism is a POSIX record lock (fcntl F_SETLK, F_WRLCK over the whole file) on
 * DIR/lock, taken without waiting and held until the process ends. Why this one:
 * - NFS implements exactly this lock (NFSv4 in the protocol, NFSv3 through NLM/lockd), so a
 *   lock taken on one node is seen on every other; flock() is emulated with it on Linux NFS
 *   clients but is node-local elsewhere (and with local_lock=), silently.
 * - The kernel drops it when the holder dies, however it dies (SIGKILL, OOM; a node that
 *   crashes: the NFS server drops it when the dead client's lease expires, 90 s by default),
 *   so a crash never leaves a stale lock. A lease file with a heartbeat would need
 *   synchronised clocks and a timeout, and a suspended job (SIGSTOP, Slurm's suspend) would
 *   lose its lease while alive: two engines.
 * - Taking a lock makes an NFS client revalidate its cache, so the new holder sees the
 *   checkpoints the previous one wrote.
 * The price of POSIX locks: closing ANY descriptor of the file drops the lock, and a child
 * does not inherit it. So the file is opened once, here, and by nothing else.
 *
 * What the file says is only for messages: one line of JSON, {"host", "pid", "since"}, written
 * by the holder once it has the lock. */
#include "joblock.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "contract.h"

/* The holder's line, for the message of a second engine (it may be empty: the holder writes it
 * after taking the lock). */
static void read_holder(int fd, char *who, size_t n)
{
    ssize_t got = pread(fd, who, n - 1, 0);
    who[got > 0 ? got : 0] = 0;
    who[strcspn(who, "\n")] = 0;
}

static void write_holder(int fd, const char *path)
{
    char host[256] = "", line[400];
    if (gethostname(host, sizeof host - 1))
        snprintf(host, sizeof host, "?");
    int len = snprintf(line, sizeof line, "{\"host\": \"%s\", \"pid\": %ld, \"since\": %lld}\n",
                       host, (long)getpid(), (long long)time(NULL));
    /* for messages only: the lock is held whether or not this is written */
    if (ftruncate(fd, 0) != 0 || pwrite(fd, line, (size_t)len, 0) != len)
        fprintf(stderr, "demq-engine run: cannot write '%s' (the holder's name): %s\n", path,
                strerror(errno));
}

static int refused(int fd, const char *dir, const char *path, int err, char *msg, size_t n_msg)
{
    if (err != EAGAIN && err != EACCES) {
        snprintf(msg, n_msg, "cannot lock '%s': %s", path, strerror(err));
        return -err;
    }
    char who[300];
    read_holder(fd, who, sizeof who);
    snprintf(msg, n_msg,
             "job directory '%s' is in use by another demq-engine (%s): refusing to run it "
             "twice at once",
             dir, who[0] ? who : "its lock file names no holder yet");
    return -EAGAIN;
}

int dem_joblock_take(struct dem_joblock *l, const char *dir, char *msg, size_t n_msg)
{
    char path[PATH_MAX];
    l->fd = -1;
    if (demq_path_join(path, sizeof path, dir, DEMQ_JOB_LOCK)) {
        snprintf(msg, n_msg, "the path of '%s/%s' is too long", dir, DEMQ_JOB_LOCK);
        return -ENAMETOOLONG;
    }
    int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) {
        const int err = errno;
        snprintf(msg, n_msg, "cannot open '%s': %s", path, strerror(err));
        return -err;
    }
    struct flock fl = {.l_type = F_WRLCK, .l_whence = SEEK_SET, .l_start = 0, .l_len = 0};
    if (fcntl(fd, F_SETLK, &fl) != 0) {
        int rc = refused(fd, dir, path, errno, msg, n_msg);
        close(fd);
        return rc;
    }
    write_holder(fd, path);
    l->fd = fd;
    return 0;
}

void dem_joblock_release(struct dem_joblock *l)
{
    if (l->fd >= 0)
        close(l->fd); /* drops the lock */
    l->fd = -1;
}
