/* jobdir.c - the two things every file of the job layer needs: paths in the job directory
 * that fail instead of being truncated, and the job's messages (errmsg for its errors, the
 * note callback for what it has to say). No file of the job layer is below it. */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "job_internal.h"

int dem_jobdir_path(struct dem_job *j, char *out, const char *dir, const char *name)
{
    if (demq_path_join(out, PATH_MAX, dir, name))
        return dem_jobdir_fail(j, DEM_EINVAL, "path too long: '%s/%s'", dir, name);
    return DEM_OK;
}

int dem_jobdir_fail(struct dem_job *j, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(j->errmsg, sizeof j->errmsg, fmt, ap);
    va_end(ap);
    return code;
}

void dem_jobdir_note(const struct dem_job *j, const char *fmt, ...)
{
    if (!j->o.note)
        return;
    char msg[2 * PATH_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    j->o.note(msg);
}

int dem_jobdir_mkdir(struct dem_job *j, const char *path)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return DEM_OK;
        errno = ENOTDIR;
    }
    return dem_jobdir_fail(j, DEM_EIO, "cannot make directory '%s': %s", path, strerror(errno));
}
