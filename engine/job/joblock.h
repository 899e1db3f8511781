/* joblock.h - never two engines on one job directory: the exclusive lock that `demq-engine run`
 * holds on DIR/lock for its whole life (joblock.c, schema/job.md). */
#ifndef DEM_JOBLOCK_H
#define DEM_JOBLOCK_H

#include <stddef.h>

struct dem_joblock {
    int fd; /* -1 when not held */
};

/* Takes the lock of the job directory dir (which exists), without waiting: 0 (held until
 * dem_joblock_release or the process ends), -EAGAIN if another process holds it (msg names the
 * holder as its lock file says: host, pid, since when), or another -errno (msg says what
 * failed). */
int dem_joblock_take(struct dem_joblock *l, const char *dir, char *msg, size_t n_msg);
void dem_joblock_release(struct dem_joblock *l);

#endif
