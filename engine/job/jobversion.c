/* jobversion.c - the version rule: a job is continued only by the engine version that started
 * it. A version bump is how the engine says that its numbers changed (the same input gives
 * other bits: another summation order, a corrected force law), so a resume by another version
 * would write one trajectory with two models in it, silently. The version that started the
 * job is params.json's engine_version; each checkpoint records the version that wrote it (its
 * engine_version attribute); both must be this engine's. Refused (the caller exits 65) with a
 * reason naming the file and both versions. Kernels and thread counts are not part of the
 * rule: they give the same bits (docs/engine.md). It only reads, and leaves the files it
 * cannot read (a damaged checkpoint, a malformed params.json) to their readers. */
#include "jobversion.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>

#include "contract.h"
#include "dem_h5.h"

static int refuse(char *msg, size_t n_msg, const char *file, const char *theirs, const char *ours)
{
    snprintf(msg, n_msg,
             "'%s' was written by demq-engine %s, this is %s: a job is continued only by the "
             "engine version that started it (another version may compute other numbers); run "
             "it with demq-engine %s, or submit it again as a new job",
             file, theirs, ours, theirs);
    return -EPROTO;
}

static int check_params(const char *dir, const char *version, char *msg, size_t n_msg)
{
    char path[PATH_MAX];
    if (demq_path_join(path, sizeof path, dir, DEMQ_JOB_PARAMS))
        return 0;
    json_t *j = json_load_file(path, 0, NULL);
    const char *v = json_string_value(json_object_get(j, "engine_version"));
    int rc = v && strcmp(v, version) ? refuse(msg, n_msg, path, v, version) : 0;
    json_decref(j);
    return rc;
}

static int check_checkpoint(const char *path, const char *version, char *msg, size_t n_msg)
{
    struct dem_h5 h;
    char err[256], v[64];
    if (dem_h5_open(&h, path, err, sizeof err))
        return 0;
    int has_version = dem_h5_get_string(&h, "/", "engine_version", v, sizeof v) == 0;
    dem_h5_close(&h);
    return has_version && strcmp(v, version) ? refuse(msg, n_msg, path, v, version) : 0;
}

static int check_checkpoints(const char *dir, const char *version, char *msg, size_t n_msg)
{
    char cdir[PATH_MAX], path[PATH_MAX];
    if (demq_path_join(cdir, sizeof cdir, dir, DEMQ_JOB_CHECKPOINTS))
        return 0;
    DIR *d = opendir(cdir);
    struct dirent *e;
    int rc = 0;
    while (!rc && d && (e = readdir(d))) {
        uint64_t step;
        if (demq_checkpoint_step(e->d_name, &step) &&
            !demq_path_join(path, sizeof path, cdir, e->d_name))
            rc = check_checkpoint(path, version, msg, n_msg);
    }
    if (d)
        closedir(d);
    return rc;
}

int dem_jobversion_check(const char *dir, const char *version, char *msg, size_t n_msg)
{
    int rc = check_params(dir, version, msg, n_msg);
    return rc ? rc : check_checkpoints(dir, version, msg, n_msg);
}
