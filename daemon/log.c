/* log.c - demqd's log: one line per event, to DIR/demqd.log and to stderr. It never gives up
 * on the file: a failed write (a full disk) keeps the descriptor, counts the lines lost and
 * says so in the first line that gets through again; SIGHUP opens the file again by name. It
 * knows nothing of jobs or the loop. */
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "demqd.h"
#include "fault.h"

double demqd_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int write_all(int fd, const char *s, size_t n)
{
    if (DEMQ_FAULT_POINT("log.write"))
        return -1;
    while (n) {
        ssize_t w = write(fd, s, n);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        s += w;
        n -= (size_t)w;
    }
    return 0;
}

static size_t stamp(char *line, size_t size)
{
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    size_t n = strftime(line, size, "%Y-%m-%dT%H:%M:%SZ ", &tm);
    int k = snprintf(line + n, size - n, "demqd[%ld]: ", (long)getpid());
    return n + (k > 0 ? (size_t)k : 0);
}

/* A line that reached the file after others did not: how many were lost. */
static void note_lost(struct demqd_log *l)
{
    char line[160];
    size_t n = stamp(line, sizeof line);
    snprintf(line + n, sizeof line - n, "%llu log line(s) lost: the log could not be written\n",
             (unsigned long long)l->n_lost);
    if (!write_all(l->fd, line, strlen(line)))
        l->n_lost = 0;
}

void demqd_log(struct demqd *d, const char *fmt, ...)
{
    struct demqd_log *l = &d->log;
    char line[2048];
    size_t n = stamp(line, sizeof line);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line + n, sizeof line - n - 1, fmt, ap);
    va_end(ap);
    strcat(line, "\n");
    if (l->fd >= 0) {
        if (l->n_lost)
            note_lost(l);
        if (l->n_lost || write_all(l->fd, line, strlen(line)))
            l->n_lost++;
    }
    fputs(line, stderr);
}

int demqd_log_open(struct demqd *d, const char *path)
{
    if (strlen(path) >= sizeof d->log.path)
        return -ENAMETOOLONG;
    int fd = open(path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0600);
    if (fd < 0)
        return -errno;
    if (d->log.fd >= 0)
        close(d->log.fd);
    d->log.fd = fd;
    if (path != d->log.path && snprintf(d->log.path, sizeof d->log.path, "%s", path) < 0)
        d->log.path[0] = 0;
    return 0;
}

int demqd_log_reopen(struct demqd *d)
{
    return demqd_log_open(d, d->log.path);
}
