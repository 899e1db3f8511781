/* job.c - one whole cyclic-shear job in its job directory (MODEL.md 5, schema/job.md):
 *
 * DIR/params.json   the job's parameters, written first (atomically), then only read
 * DIR/packing.h5    the jammed start (made here from the seed, or a copy of the packing)
 * DIR/traj/         stroboscopic frames and high-resolution cycles (record.c)
 * DIR/checkpoints/  the whole state, the newest two (ckpt.c)
 * DIR/progress      one JSON object, replaced atomically every few seconds
 * DIR/result.json   written last: the job is finished and the directory is never rewritten
 *
 * The parameters, file names and progress record are the contract's (schema/contract/). The
 * job knows nothing of options, signals or the daemon: it is given a descriptor for progress
 * lines, a flag to stop at, and a function for its notes.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "job_internal.h"
#include "jobversion.h"

void dem_job_opts_defaults(struct dem_job_opts *o)
{
    *o = (struct dem_job_opts){.progress_fd = -1,
                               .progress_interval_s = 2.0,
                               .checkpoint_every_cycles = 1,
                               .checkpoint_min_wall_s = 30.0,
                               .checkpoint_wall_s = 600.0,
                               .threads = 1};
}

/* DIR/name into out (PATH_MAX) */
static int path_of(struct dem_job *j, const char *name, char *out)
{
    return dem_jobdir_path(j, out, j->dir, name);
}

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

int dem_job_exists(const char *dir)
{
    char path[PATH_MAX];
    return !demq_path_join(path, sizeof path, dir, DEMQ_JOB_PARAMS) && exists(path);
}

/* ---- JSON files ----------------------------------------------------------------------- */

/* Writes obj to path as path.tmp renamed over it; durable: fsync'ed, and the directory too. */
static int write_json_file(struct dem_job *j, const char *path, json_t *obj, int durable)
{
    char tmp[PATH_MAX + 8], msg[512];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *fp = fopen(tmp, "w");
    if (!fp)
        return dem_jobdir_fail(j, DEM_EIO, "cannot write '%s': %s", tmp, strerror(errno));
    int bad = json_dumpf(obj, fp, JSON_INDENT(2) | JSON_REAL_PRECISION(17) | JSON_SORT_KEYS) != 0 ||
              fputc('\n', fp) == EOF;
    if (!durable) {
        bad |= fclose(fp) != 0;
        if (!bad && rename(tmp, path) != 0)
            bad = 1;
        if (bad) {
            dem_jobdir_fail(j, DEM_EIO, "cannot write '%s': %s", path, strerror(errno));
            remove(tmp);
            return DEM_EIO;
        }
        return DEM_OK;
    }
    if (bad) {
        fclose(fp);
        remove(tmp);
        return dem_jobdir_fail(j, DEM_EIO, "cannot write '%s': %s", tmp, strerror(errno));
    }
    if (dem_file_commit(fp, tmp, path, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EIO, "%s", msg);
    return DEM_OK;
}

/* ---- opening: params.json --------------------------------------------------------------- */

/* An existing job's parameters: params.json, with which what was given must agree. */
static int read_params(struct dem_job *j, const char *path, const struct demq_job_params *given)
{
    json_error_t jerr;
    json_t *file = json_load_file(path, 0, &jerr);
    char msg[512];
    int rc = DEM_OK;
    if (!file || !json_is_object(file))
        rc = dem_jobdir_fail(j, DEM_EFORMAT, "'%s' is not a job parameter file: %s (line %d)", path,
                             jerr.text, jerr.line);
    else if (demq_job_params_from_file(&j->p, file, msg, sizeof msg))
        rc = dem_jobdir_fail(j, DEM_EFORMAT, "'%s' %s", path, msg);
    else if (demq_job_params_conflict(&j->p, given, msg, sizeof msg))
        rc = dem_jobdir_fail(j, DEM_EINVAL, "%s in '%s'", msg, path);
    json_decref(file);
    return rc;
}

/* The number of disks of a new job's packing, before anything is written (params.json holds
 * it). */
static int peek_packing_size(struct dem_job *j, const struct demq_job_params *given)
{
    struct dem_system s;
    struct dem_history h;
    memset(&s, 0, sizeof s);
    int rc = dem_packing_load(&s, j->p.packing, &h);
    if (rc)
        return dem_jobdir_fail(j, rc == DEM_EIO ? DEM_ENOINPUT : rc, "%s", s.errmsg);
    if ((given->given >> DEMQ_P_N & 1u) && s.n != j->p.n)
        rc = dem_jobdir_fail(j, DEM_EINVAL, "--n %llu but the packing '%s' has %zu disks",
                             (unsigned long long)j->p.n, j->p.packing, s.n);
    j->p.n = s.n;
    dem_history_release(&h);
    dem_system_release(&s);
    return rc;
}

/* The cell must hold the boundary layers: L - 2 (4a) >= 4 R_L at phi about 0.84 (the exact
 * test is made on the packing). */
static int check_size(struct dem_job *j)
{
    const uint64_t n = j->p.n;
    const double disk = 0.5 * DEM_PI * (1.0 + 1.4 * 1.4), need = 2.0 * 4.0 + 4.0 * 1.4;
    const double side = sqrt((double)n * disk / 0.84);
    if (n < 2 || side < need)
        return dem_jobdir_fail(
            j, DEM_EINVAL,
            "--n %llu disks make a cell of side about %.3g: too small for boundary "
            "layers of 4a (the side must exceed %.3g: N >= %.0f)",
            (unsigned long long)n, side, need, ceil(need * need * 0.84 / disk));
    if (n > UINT32_MAX)
        return dem_jobdir_fail(j, DEM_EINVAL, "--n %llu is too many disks", (unsigned long long)n);
    return DEM_OK;
}

/* What the engine requires of any job, given or read (the contract's ranges apply to what is
 * given on a command line or to the daemon); resolves the length in cycles. */
static int check_params(struct dem_job *j)
{
    const struct demq_job_params *p = &j->p;
    struct dem_shear_params sp;
    dem_shear_defaults(&sp);
    sp.gamma_amp = p->gamma;
    sp.pressure = p->pressure;
    sp.inertial = p->inertial_number;
    sp.barostat_time = p->barostat_time;
    char msg[256];
    if (!(p->mu >= 0.0) || !isfinite(p->mu))
        return dem_jobdir_fail(j, DEM_EINVAL, "friction mu must be >= 0, got %g", p->mu);
    if (dem_shear_check(&sp, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EINVAL, "%s", msg);
    if (!(p->skin > 0.0))
        return dem_jobdir_fail(j, DEM_EINVAL, "--skin must be > 0, got %g", p->skin);
    int rc = check_size(j);
    if (rc)
        return rc;
    if (!p->cycles && !(p->strain > 0.0))
        return dem_jobdir_fail(j, DEM_EINVAL, "--strain must be > 0, got %g", p->strain);
    int is_capped;
    j->cycles = demq_job_params_cycles(p, &is_capped);
    if (is_capped)
        dem_jobdir_note(j, "strain %g at Gamma = %g is %.0f cycles: capped at %d", p->strain,
                        p->gamma, ceil(p->strain / (4.0 * p->gamma) - 1e-9), DEMQ_CYCLES_MAX);
    if (j->cycles > DEMQ_CYCLES_MAX)
        return dem_jobdir_fail(j, DEM_EINVAL, "--cycles %llu is more than the cap of %d",
                               (unsigned long long)j->cycles, DEMQ_CYCLES_MAX);
    for (size_t k = 0; k < p->n_hires; k++)
        if (p->hires[k] >= j->cycles)
            return dem_jobdir_fail(
                j, DEM_EINVAL, "hires cycle %llu is not in the run (cycles 0 to %llu)",
                (unsigned long long)p->hires[k], (unsigned long long)j->cycles - 1);
    return DEM_OK;
}

/* A new job's parameters: what was given, checked by the contract's rules. */
/* Before anything in the job directory is written: this process is the only engine there
 * (joblock.c), and the directory was started by this engine version (jobversion.c). What was
 * read before the lock is read again under it: another engine may have created or finished
 * the job meanwhile. */
static int guard(struct dem_job *j, const char *params, const char *result)
{
    char msg[1200];
    int rc = dem_joblock_take(&j->lock, j->dir, msg, sizeof msg);
    if (rc)
        return dem_jobdir_fail(j, rc == -EAGAIN ? DEM_ELOCKED : DEM_EIO, "%s", msg);
    if (exists(result)) {
        j->is_finished = 1;
        return DEM_OK;
    }
    if (!j->is_existing && exists(params))
        return dem_jobdir_fail(j, DEM_ELOCKED, "job '%s' was started by another engine meanwhile",
                               j->dir);
    if (dem_jobversion_check(j->dir, DEM_VERSION, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EINVAL, "%s", msg);
    return DEM_OK;
}

static int new_params(struct dem_job *j, const struct demq_job_params *given)
{
    char msg[512];
    if (demq_job_params_copy(&j->p, given))
        return dem_jobdir_fail(j, DEM_ENOMEM, "out of memory");
    if (demq_job_params_check(&j->p, 1, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EINVAL, "%s", msg);
    return j->p.packing ? peek_packing_size(j, given) : DEM_OK;
}

int dem_job_open(struct dem_job *j, const char *dir, const struct demq_job_params *given,
                 const struct dem_job_opts *o)
{
    memset(j, 0, sizeof *j);
    j->lock.fd = -1;
    demq_job_params_init(&j->p);
    if (o)
        j->o = *o;
    else
        dem_job_opts_defaults(&j->o);
    char params[PATH_MAX], result[PATH_MAX];
    if (!(j->dir = strdup(dir)))
        return dem_jobdir_fail(j, DEM_ENOMEM, "out of memory");
    int rc = path_of(j, DEMQ_JOB_PARAMS, params);
    if (!rc)
        rc = path_of(j, DEMQ_JOB_RESULT, result);
    if (rc)
        return rc;
    j->is_existing = exists(params);
    j->is_finished = exists(result);
    rc = j->is_existing ? read_params(j, params, given) : new_params(j, given);
    if (!rc)
        rc = check_params(j);
    if (rc || j->is_finished)
        return rc;
    rc = dem_jobdir_mkdir(j, j->dir);
    if (!rc)
        rc = guard(j, params, result);
    if (rc || j->is_finished)
        return rc;
    /* before the length is resolved: a length given as a strain is recorded as one */
    j->params_json = demq_job_params_file(&j->p, DEM_VERSION);
    if (!j->params_json)
        return dem_jobdir_fail(j, DEM_ENOMEM, "out of memory");
    return j->is_existing ? DEM_OK : write_json_file(j, params, j->params_json, 1);
}

/* ---- progress --------------------------------------------------------------------------- */

static void write_progress(struct dem_job *j, json_t *o);

/* DIR/progress, and a JSON line on the progress descriptor (the daemon's pipe); a failure to
 * write either is noted, and the job goes on. */
static void emit(struct dem_job *j, const char *state, int has_shear)
{
    const uint64_t per_cycle = 4 * j->sh.n_quarter;
    const double left = (double)(j->cycles - j->sh.cycle) * (double)per_cycle - (double)j->sh.k;
    const struct demq_progress pr = {.state = state,
                                     .cycle = j->sh.cycle,
                                     .cycles = j->cycles,
                                     .step = j->s.step,
                                     .steps_total = j->cycles * per_cycle,
                                     .gamma = j->sh.gamma,
                                     .phi = has_shear ? dem_shear_phi(&j->sh) : 0.0,
                                     .pressure = j->sh.p_mobile,
                                     .H = j->sh.H,
                                     .steps_per_s = j->rate,
                                     .eta_s = j->rate > 0.0 ? left / j->rate : -1.0,
                                     .unix_time = (double)time(NULL)};
    json_t *o = demq_progress_json(&pr, has_shear);
    write_progress(j, o);
    json_decref(o);
}

/* The record o (NULL: none) to the descriptor and DIR/progress. */
static void write_progress(struct dem_job *j, json_t *o)
{
    char *line = o ? json_dumps(o, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(10)) : NULL;
    if (line && j->o.progress_fd >= 0) {
        size_t len = strlen(line), off = 0;
        line[len] = '\n';
        while (off < len + 1) {
            ssize_t w = write(j->o.progress_fd, line + off, len + 1 - off);
            if (w < 0 && errno == EINTR)
                continue;
            if (w <= 0) {
                j->o.progress_fd = -1; /* the reader went away: the job goes on */
                break;
            }
            off += (size_t)w;
        }
    }
    free(line);
    char path[PATH_MAX];
    if (o && (path_of(j, DEMQ_JOB_PROGRESS, path) || write_json_file(j, path, o, 0)))
        dem_jobdir_note(j, "%s", j->errmsg);
}

/* The progress record while jamming: phi and pressure now, and the jam's estimated fraction
 * and ETA (from the fraction made by this process in its wall time). */
static void emit_jam(struct dem_job *j, const struct dem_jam *jam, double f0, double t0,
                     uint64_t steps0)
{
    const double now = dem_clock_wall_s(), f = dem_jam_progress(jam);
    const double rate = now > t0 ? (double)(jam->r.n_dem_steps - steps0) / (now - t0) : 0.0;
    const struct demq_progress_jam pr = {
        .phi = jam->phi,
        .pressure = dem_jam_pressure(jam),
        .target_pressure = jam->p.pressure,
        .fraction = f,
        .steps_per_s = rate,
        .eta_s = f - f0 > 0.01 && now > t0 ? (1.0 - f) * (now - t0) / (f - f0) : -1.0,
        .jam_step = jam->r.n_dem_steps,
        .unix_time = (double)time(NULL)};
    json_t *o = demq_progress_jam_json(&pr);
    write_progress(j, o);
    json_decref(o);
}

/* ---- starting: the packing, the cell, frame 0 -------------------------------------------- */

static int copy_file(struct dem_job *j, const char *from, const char *to)
{
    char tmp[PATH_MAX + 8], msg[512];
    snprintf(tmp, sizeof tmp, "%s.tmp", to);
    FILE *in = fopen(from, "rb");
    if (!in)
        return dem_jobdir_fail(j, DEM_ENOINPUT, "cannot open packing '%s': %s", from,
                               strerror(errno));
    FILE *out = fopen(tmp, "wb");
    if (!out) {
        fclose(in);
        return dem_jobdir_fail(j, DEM_EIO, "cannot write '%s': %s", tmp, strerror(errno));
    }
    char buf[65536];
    size_t got;
    int bad = 0;
    while ((got = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, got, out) != got)
            bad = 1;
    bad |= ferror(in);
    fclose(in);
    if (bad) {
        fclose(out);
        remove(tmp);
        return dem_jobdir_fail(j, DEM_EIO, "cannot copy '%s' to '%s'", from, to);
    }
    if (dem_file_commit(out, tmp, to, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EIO, "%s", msg);
    return DEM_OK;
}

/* Reads the packing into j->s and j->hist. */
static int load_packing(struct dem_job *j, const char *path)
{
    int rc = dem_packing_load(&j->s, path, &j->hist);
    if (rc)
        return dem_jobdir_fail(j, rc == DEM_EIO ? DEM_ENOINPUT : rc, "%s", j->s.errmsg);
    if (j->s.n != j->p.n)
        return dem_jobdir_fail(j, DEM_EINVAL, "--n %llu but the packing '%s' has %zu disks",
                               (unsigned long long)j->p.n, path, j->s.n);
    return DEM_OK;
}

/* The jammed packing of the seed, written to path: resumed from the jamming checkpoint if
 * there is one, run in stretches of JAM_STRETCH_WORK / N DEM steps (a fraction of a second at
 * any N, so that a stop is answered as promptly as in the shear), checkpointed every
 * checkpoint_wall_s and when stopped (*o.stop, or o.jam_stop_after DEM steps): then
 * JOB_SUSPENDED, with the checkpoint written and the progress record 'checkpointed'. */
#define JAM_STRETCH_WORK 2e7 /* particle-steps */
#define JOB_SUSPENDED 1

static int jam(struct dem_job *j, const char *path)
{
    struct dem_jam_params jp;
    dem_jam_defaults(&jp);
    jp.threads = j->o.threads;
    jp.n = (size_t)j->p.n;
    jp.mu = j->p.mu;
    jp.seed = j->p.seed;
    jp.pressure = j->p.pressure;
    jp.skin = j->p.skin;
    char msg[256];
    if (dem_jam_check(&jp, msg, sizeof msg))
        return dem_jobdir_fail(j, DEM_EINVAL, "%s", msg);
    struct dem_jam jam;
    int err = dem_ckpt_jam_resume(j, &jam, &jp);
    if (err == 0 && (err = dem_jam_start(&jam, &jp)) != DEM_OK)
        err = dem_jobdir_fail(j, err == DEM_EINVAL ? DEM_EINVAL : DEM_EIO, "jamming: %s",
                              jam.s.errmsg);
    double t_ckpt = dem_clock_wall_s();
    const uint64_t stretch = (uint64_t)fmax(10.0, JAM_STRETCH_WORK / (double)jp.n);
    int done = err < 0 ? err : 0;
    const double t0 = dem_clock_wall_s(), f0 = done ? 0.0 : dem_jam_progress(&jam);
    const uint64_t steps0 = done ? 0 : jam.r.n_dem_steps;
    double t_progress = t0;
    if (!done)
        emit_jam(j, &jam, f0, t0, steps0);
    while (done == 0) {
        const uint64_t steps = jam.r.n_dem_steps, after = j->o.jam_stop_after;
        if ((j->o.stop && *j->o.stop) || (after && steps >= after)) {
            err = dem_ckpt_jam_write(j, &jam);
            if (!err) {
                j->jam_steps = steps;
                emit(j, DEMQ_PROGRESS_CHECKPOINTED, 0);
                err = JOB_SUSPENDED;
            }
            break;
        }
        done = dem_jam_advance(&jam, after && after - steps < stretch ? after - steps : stretch);
        if (done < 0) {
            err = dem_jobdir_fail(j, done == DEM_EINVAL ? DEM_EINVAL : DEM_EIO, "jamming: %s",
                                  jam.s.errmsg);
            break;
        }
        if (!done && dem_clock_wall_s() - t_progress >= j->o.progress_interval_s) {
            emit_jam(j, &jam, f0, t0, steps0);
            t_progress = dem_clock_wall_s();
        }
        if (!done && dem_clock_wall_s() - t_ckpt >= j->o.checkpoint_wall_s) {
            if ((err = dem_ckpt_jam_write(j, &jam)) != DEM_OK)
                break;
            t_ckpt = dem_clock_wall_s();
        }
    }
    if (done != 1) {
        dem_jam_release(&jam);
        return err;
    }
    struct dem_system js;
    struct dem_jam_result jr;
    memset(&js, 0, sizeof js);
    err = dem_jam_take(&jam, &js, &jr);
    dem_jam_release(&jam);
    if (err) {
        dem_jobdir_fail(j, DEM_EIO, "jamming: %s", js.errmsg);
        if (js.n)
            dem_system_release(&js);
        return DEM_EIO;
    }
    struct dem_packing_info info = {.has_jam = 1, .jam = jp, .result = jr, .law = js.law};
    err = dem_packing_write(&js, path, &info);
    if (err)
        dem_jobdir_fail(j, DEM_EIO, "%s", js.errmsg);
    else
        dem_ckpt_jam_remove(j); /* the packing holds it all now */
    dem_system_release(&js);
    return err ? DEM_EIO : DEM_OK;
}

/* The jammed start: DIR/packing.h5 (or .data), made or copied once and then always read. */
static int prepare_packing(struct dem_job *j)
{
    char used[PATH_MAX];
    const char *p = j->p.packing;
    if (p) {
        const int is_h5 = dem_file_is_hdf5(p);
        if (is_h5 < 0)
            return dem_jobdir_fail(j, DEM_ENOINPUT, "cannot open packing '%s': %s", p,
                                   strerror(errno));
        int rc = path_of(j, is_h5 ? DEMQ_JOB_PACKING_H5 : DEMQ_JOB_PACKING_DATA, used);
        if (!rc && !exists(used))
            rc = copy_file(j, p, used);
        return rc ? rc : load_packing(j, used);
    }
    int rc = path_of(j, DEMQ_JOB_PACKING_H5, used);
    if (!rc && !exists(used))
        rc = jam(j, used);
    else if (!rc)
        dem_ckpt_jam_remove(j); /* left by a stop between the packing and its removal */
    return rc ? rc : load_packing(j, used);
}

/* A fresh start: the packing, the cell, frame 0. */
static int start_fresh(struct dem_job *j)
{
    int rc = prepare_packing(j);
    if (rc)
        return rc;
    struct dem_shear_params sp;
    dem_shear_defaults(&sp);
    sp.gamma_amp = j->p.gamma;
    sp.pressure = j->p.pressure;
    sp.inertial = j->p.inertial_number;
    sp.barostat_time = j->p.barostat_time;
    dem_law_paper(&j->s.law, j->p.mu);
    int err = dem_shear_prepare(&j->sh, &j->s, &sp);
    if (!err)
        err = dem_system_setup_history(&j->s, j->p.skin, &j->hist);
    if (!err)
        err = dem_shear_start(&j->sh, &j->s);
    if (err)
        return dem_jobdir_fail(j, err == DEM_EINVAL || err == DEM_EFORMAT ? err : DEM_EIO, "%s",
                               j->s.errmsg);
    j->hires_stride = (uint64_t)llround(0.002 / j->sh.dgamma);
    if (j->hires_stride < 1)
        j->hires_stride = 1;
    rc = dem_record_clean(j, UINT64_MAX, UINT64_MAX);
    if (!rc)
        rc = dem_record_open_strobe(j);
    return rc ? rc : dem_record_strobe_frame(j);
}

int dem_job_start(struct dem_job *j)
{
    j->wall_start = dem_clock_wall_s();
    emit(j, DEMQ_PROGRESS_STARTING, 0);
    int rc = dem_ckpt_resume(j);
    if (rc == 1) {
        /* the trajectory as the checkpoint knows it: later segments and hires cycles go */
        rc = dem_record_clean(j, j->strobe.n_committed, j->sh.cycle);
    } else if (rc == 0) {
        if (j->is_existing)
            dem_jobdir_note(j, "job '%s' has no usable checkpoint: starting it over", j->dir);
        rc = start_fresh(j);
        if (rc == JOB_SUSPENDED) {
            j->is_suspended = 1; /* stopped while jamming, the jam checkpointed */
            return DEM_OK;
        }
        if (!rc)
            rc = dem_job_checkpoint(j); /* the start itself: a crash now resumes without
                                         * re-jamming */
    }
    if (rc)
        return rc;
    j->t_loop = j->t_last_progress = j->t_checkpoint = dem_clock_wall_s();
    j->step_loop = j->step_last_progress = j->s.step;
    j->rate = 0.0;
    /* the cost split of result.json: the steps (of which neighbour list and forces, timed in
     * dem_system_forces) and everything else in the loop (frames, checkpoints, progress) */
    j->t_steps = 0.0;
    j->s.timing.on = 1;
    j->s.n_threads = j->o.threads;
    j->s.timing.neigh_s = j->s.timing.forces_s = 0.0;
    emit(j, DEMQ_PROGRESS_RUNNING, 1);
    return DEM_OK;
}

/* ---- stepping ---------------------------------------------------------------------------- */

/* The hires frame after a step, and the file's end with its cycle. */
static int hires_after(struct dem_job *j, int is_cycle_end)
{
    if (!j->is_hires_open || !(is_cycle_end || dem_record_hires_due(j, j->sh.k)))
        return DEM_OK;
    int rc = dem_record_hires_frame(j);
    if (rc || !is_cycle_end)
        return rc;
    if (dem_traj_flush(&j->hires))
        return dem_jobdir_fail(j, DEM_EIO, "trajectory: %s", j->hires.errmsg);
    dem_traj_release(&j->hires);
    j->is_hires_open = 0;
    j->hires_next++;
    return DEM_OK;
}

/* A cycle's end: the stroboscopic frame; 1 if a checkpoint is due by the cycle count. */
static int cycle_end(struct dem_job *j)
{
    const int esc = dem_shear_escaped(&j->sh, &j->s);
    if (esc >= 0)
        return dem_jobdir_fail(
            j, DEM_EFAIL,
            "mobile disk %d left the cell at cycle %llu (the boundary layers opened; "
            "Gamma = %g is too large for them)",
            esc, (unsigned long long)j->sh.cycle, j->p.gamma);
    int rc = dem_record_strobe_frame(j);
    if (rc)
        return rc;
    j->p_sum = 0.0;
    j->p_count = 0;
    return j->sh.cycle % j->o.checkpoint_every_cycles == 0 && j->sh.cycle < j->cycles &&
           dem_clock_wall_s() - j->t_checkpoint >= j->o.checkpoint_min_wall_s;
}

/* Every 1024 steps and at a cycle's end: a progress record if one is due; 1 if a checkpoint
 * is due by the wall clock. */
static int clock_due(struct dem_job *j)
{
    const double now = dem_clock_wall_s();
    if (now - j->t_last_progress >= j->o.progress_interval_s) {
        j->rate = (double)(j->s.step - j->step_last_progress) / (now - j->t_last_progress);
        j->t_last_progress = now;
        j->step_last_progress = j->s.step;
        emit(j, DEMQ_PROGRESS_RUNNING, 1);
    }
    return now - j->t_checkpoint >= j->o.checkpoint_wall_s;
}

/* One step of the protocol with what falls due at it. */
static int step_once(struct dem_job *j)
{
    int rc;
    if (j->sh.k == 0 && j->hires_next < j->p.n_hires && j->p.hires[j->hires_next] == j->sh.cycle &&
        !j->is_hires_open) {
        rc = dem_record_open_hires(j);
        if (!rc)
            rc = dem_record_hires_frame(j);
        if (rc)
            return rc;
    }
    const double t0 = dem_clock_wall_s();
    const int done = dem_shear_step(&j->sh, &j->s);
    j->t_steps += dem_clock_wall_s() - t0;
    if (done < 0)
        return dem_jobdir_fail(j, done == DEM_ENOMEM ? done : DEM_EFAIL, "%s", j->s.errmsg);
    j->p_sum += j->sh.p_mobile;
    j->p_count++;
    rc = hires_after(j, done);
    if (rc)
        return rc;
    int want_checkpoint = 0;
    if (done && (want_checkpoint = cycle_end(j)) < 0)
        return want_checkpoint;
    if ((j->s.step & 1023) == 0 || done)
        want_checkpoint |= clock_due(j);
    return want_checkpoint ? dem_job_checkpoint(j) : DEM_OK;
}

int dem_job_step(struct dem_job *j, uint64_t n_steps)
{
    for (uint64_t i = 0; i < n_steps && !dem_job_is_done(j); i++) {
        if (j->o.stop && *j->o.stop)
            break;
        int rc = step_once(j);
        if (rc)
            return rc;
    }
    return DEM_OK;
}

int dem_job_cycle(struct dem_job *j)
{
    return dem_job_step(j, 4 * j->sh.n_quarter - j->sh.k);
}

int dem_job_is_done(const struct dem_job *j)
{
    return j->sh.cycle >= j->cycles;
}

int dem_job_checkpoint(struct dem_job *j)
{
    const double t0 = dem_clock_wall_s();
    int rc = dem_ckpt_write(j);
    if (rc)
        return rc;
    j->t_checkpoint = dem_clock_wall_s();
    j->checkpoint_s += j->t_checkpoint - t0;
    return DEM_OK;
}

int dem_job_suspend(struct dem_job *j)
{
    int rc = dem_job_checkpoint(j);
    if (!rc)
        emit(j, DEMQ_PROGRESS_CHECKPOINTED, 1);
    return rc;
}

/* ---- finishing: result.json --------------------------------------------------------------- */

static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* The pressure band of the whole run (schema/job.md): every step of every cycle, and the
 * stroboscopic frames, against the target and the model's bands. */
static json_t *pressure_band_json(const struct dem_shear *sh)
{
    const struct dem_shear_band *b = &sh->band_all;
    const double P = sh->p.pressure;
    static const double q[] = {0.001, 0.01, 0.05, 0.5, 0.95, 0.99, 0.999};
    static const char *const qn[] = {"p001", "p01", "p05", "p50", "p95", "p99", "p999"};
    json_t *in = json_pack(
        "{s:o, s:o, s:o, s:I, s:I, s:I, s:f}", "min", num_or_null(b->n ? b->min : NAN), "max",
        num_or_null(b->n ? b->max : NAN), "mean", num_or_null(b->n ? b->sum / (double)b->n : NAN),
        "n_steps", (json_int_t)b->n, "n_cycles", (json_int_t)sh->n_cycles, "n_cycles_within",
        (json_int_t)sh->n_cycles_within, "tolerance", DEM_SHEAR_CYCLE_TOL);
    for (size_t k = 0; in && k < sizeof q / sizeof q[0]; k++)
        json_object_set_new(in, qn[k], num_or_null(dem_shear_band_quantile(b, q[k], P)));
    const double nf = (double)sh->n_frames;
    json_t *fr = json_pack(
        "{s:o, s:o, s:o, s:I, s:I, s:f}", "min", num_or_null(nf > 0 ? sh->frame_p_min : NAN), "max",
        num_or_null(nf > 0 ? sh->frame_p_max : NAN), "mean",
        num_or_null(nf > 0 ? sh->frame_p_sum / nf : NAN), "n_frames", (json_int_t)sh->n_frames,
        "n_frames_within", (json_int_t)sh->n_frames_within, "tolerance", DEM_SHEAR_FRAME_TOL);
    return json_pack("{s:f, s:o, s:o}", "target", P, "in_cycle", in, "frames", fr);
}

/* result.json: what the job ended at, and this process's share and costs. */
static json_t *result_json(struct dem_job *j, const char *packing, double wall, double loop)
{
    const double steps = (double)(j->s.step - j->step_loop);
    const double per = steps > 0 ? 1e9 / (steps * (double)j->s.n) : 0.0;
    struct dem_coordination cz;
    if (dem_shear_coordination(&j->sh, &j->s, &cz))
        return NULL;
    const struct dem_shear *sh = &j->sh;
    json_t *res = json_pack(
        "{s:s, s:i, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:I, s:f, s:f, s:f, s:f, s:I, s:f, s:s}",
        "format", "demq-result", "format_version", 1, "cycles", (json_int_t)sh->cycle, "steps",
        (json_int_t)j->s.step, "phi", dem_shear_phi(sh), "pressure_cycle_mean", j->last_p_mean, "z",
        cz.z, "H", sh->H, "L", sh->L, "n_quarter", (json_int_t)sh->n_quarter, "dgamma", sh->dgamma,
        "barostat_time", sh->tau_p, "t_acoustic", sh->t_acoustic, "t_cycle", sh->t_cycle,
        "n_boundary", (json_int_t)sh->n_boundary, "wall_s", wall, "packing", packing);
    if (!res)
        return NULL;
    /* this process's share: a resumed job reports the part it ran */
    json_object_set_new(res, "steps_this_process", json_integer((json_int_t)steps));
    json_object_set_new(res, "checkpoints_this_process",
                        json_integer((json_int_t)j->n_checkpoints));
    json_object_set_new(res, "checkpoint_s_this_process", json_real(j->checkpoint_s));
    json_object_set_new(res, "checkpoint_bytes_last",
                        json_integer((json_int_t)j->checkpoint_bytes));
    json_object_set_new(res, "ns_per_particle_step", json_real(per * loop));
    json_object_set_new(res, "threads", json_integer(dem_system_threads(&j->s)));
    json_object_set_new(res, "kernel", json_string(dem_contact_kernel_name()));
    json_object_set_new(res, "pressure_band", pressure_band_json(sh));
    const double neigh = j->s.timing.neigh_s, forces = j->s.timing.forces_s;
    json_object_set_new(res, "split_ns_per_particle_step",
                        json_pack("{s:f, s:f, s:f, s:f}", "neighbour_list", per * neigh, "forces",
                                  per * forces, "integration_and_protocol",
                                  per * (j->t_steps - neigh - forces), "output",
                                  per * (loop - j->t_steps)));
    return res;
}

int dem_job_finish(struct dem_job *j, json_t **result)
{
    if (result)
        *result = NULL;
    if (dem_traj_flush(&j->strobe))
        return dem_jobdir_fail(j, DEM_EIO, "trajectory: %s", j->strobe.errmsg);
    int rc = dem_job_checkpoint(j); /* the final state */
    if (rc)
        return rc;
    const double now = dem_clock_wall_s(), loop = now - j->t_loop;
    const double steps = (double)(j->s.step - j->step_loop);
    j->rate = loop > 0.0 ? steps / loop : 0.0;
    char packing[PATH_MAX], path[PATH_MAX];
    const int is_data = j->p.packing && !dem_file_is_hdf5(j->p.packing);
    rc = path_of(j, is_data ? DEMQ_JOB_PACKING_DATA : DEMQ_JOB_PACKING_H5, packing);
    if (!rc)
        rc = path_of(j, DEMQ_JOB_RESULT, path);
    if (rc)
        return rc;
    json_t *res = result_json(j, packing, now - j->wall_start, loop);
    rc = res ? write_json_file(j, path, res, 1) : dem_jobdir_fail(j, DEM_ENOMEM, "out of memory");
    if (!rc) {
        emit(j, DEMQ_PROGRESS_FINISHED, 1);
        if (result)
            *result = json_incref(res);
    }
    json_decref(res);
    return rc;
}

void dem_job_release(struct dem_job *j)
{
    dem_traj_release(&j->strobe);
    if (j->is_hires_open)
        dem_traj_release(&j->hires);
    dem_shear_release(&j->sh);
    dem_history_release(&j->hist);
    if (j->s.n)
        dem_system_release(&j->s);
    free(j->prev_x);
    json_decref(j->params_json);
    demq_job_params_release(&j->p);
    free(j->dir);
    dem_joblock_release(&j->lock);
    memset(j, 0, sizeof *j);
}
