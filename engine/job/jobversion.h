/* jobversion.h - the version rule of a job directory: only the engine version that started a
 * job continues it (jobversion.c, schema/job.md). */
#ifndef DEM_JOBVERSION_H
#define DEM_JOBVERSION_H

#include <stddef.h>

/* 0 if nothing in the job directory dir was written by an engine version other than version
 * (params.json's engine_version, every checkpoint's engine_version attribute); -EPROTO with
 * the reason in msg otherwise. Files it cannot read are left to their readers. */
int dem_jobversion_check(const char *dir, const char *version, char *msg, size_t n_msg);

#endif
