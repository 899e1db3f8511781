/* cmd_analyze.c - demq-engine analyze: the observables of MODEL.md section 6 for one job
 * directory (analysis.c), from the stroboscopic segments and high-resolution cycles under
 * DIR/traj/, into DIR/analysis.h5 (schema/analysis.md) and DIR/analysis-cycles.csv. A job
 * that is still running is analysed as far as its complete segments go. The sweep level is
 * cmd_sweep.c. Prints one JSON object.
 */
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "dem.h"

static const char analyze_usage[] =
    "usage: demq-engine analyze --job-dir DIR [options]\n"
    "\n"
    "Analyses the trajectory of one cyclic-shear job (definitions in docs/analysis.md):\n"
    "reads DIR/traj/strobe-*.h5 in order, one frame at a time (files ending in .tmp are\n"
    "unfinished writes of a running job and are ignored), and each DIR/traj/hires-c*.h5, and\n"
    "writes DIR/analysis.h5 (schema/analysis.md) and DIR/analysis-cycles.csv (one row per\n"
    "cycle t_w: phi, dx2, dx2_s15, dx2_s50, M, M_s15, M_s50, p_dx_gt3, alpha2, M_fig2d, M_xy,\n"
    "dr2_cg, cluster, z, pressure and the pressure band of the cycle ending at the frame:\n"
    "pressure_cycle_min, _p05, _p95, _max). Mobile disks only. Values a definition cannot\n"
    "give with the frames present are NaN ('nan' in the CSV). Prints one JSON object.\n"
    "\n"
    "  --job-dir DIR          the job directory (made by 'demq-engine run')\n"
    "  --cluster-window DT    window of the clustering level and of the map's normalisation,\n"
    "                         in cycles (default 100)\n"
    "  --msd-every K          MSD origins every K cycles besides the log-spaced ones (100;\n"
    "                         0: the log-spaced ones only)\n"
    "  --voronoi-every K      local packing fractions every K cycles, and the first and last\n"
    "                         frames (100; 0: those two only)\n"
    "  --transient X          the transient is t_w Gamma < X (default 20, the paper's): G_s,\n"
    "                         the time-averaged MSD and the late clustering level start there\n"
    "\n"
    "exit status: 0 done, 64 usage, 65 malformed trajectory, 66 no job directory or no\n"
    "trajectory in it, 1 internal or I/O error (nothing is left half-written).\n"
    "\n"
    "example: demq-engine analyze --job-dir runs/mu0.1-G0.05-s1\n";

struct analyze_opts {
    const char *job_dir;
    struct dem_analysis_opts a;
};

static int parse(int argc, char **argv, struct analyze_opts *o)
{
    memset(o, 0, sizeof *o);
    dem_analysis_defaults(&o->a);
    const struct dem_cli_opt opts[] = {
        {"job-dir", DEM_CLI_STRING, &o->job_dir, NULL, NULL, NULL},
        {"cluster-window", DEM_CLI_COUNT, &o->a.cluster_window, NULL, NULL, NULL},
        {"msd-every", DEM_CLI_COUNT, &o->a.msd_every, NULL, NULL, NULL},
        {"voronoi-every", DEM_CLI_COUNT, &o->a.voronoi_every, NULL, NULL, NULL},
        {"transient", DEM_CLI_REAL, &o->a.transient, NULL, NULL, NULL},
        {NULL, 0, NULL, NULL, NULL, NULL}};
    int rc = dem_cli_parse("analyze", analyze_usage, argc, argv, opts, NULL);
    if (!rc && o->a.transient < 0.0)
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze", "--transient must be >= 0");
    if (!rc && !o->job_dir)
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze",
                          "--job-dir is required; see 'demq-engine analyze --help'");
    if (!rc && o->a.cluster_window == 0)
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze", "--cluster-window must be at least 1");
    return rc;
}

/* The high-resolution cycles present: hires-cDIGITS.h5, ascending. */
static int list_hires(const char *traj, uint64_t **cycles, size_t *n)
{
    *cycles = NULL;
    *n = 0;
    DIR *d = opendir(traj);
    if (!d)
        return -1;
    size_t cap = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        const char *s = e->d_name;
        const size_t len = strlen(s);
        if (len != 16 || strncmp(s, "hires-c", 7) || strcmp(s + len - 3, ".h5"))
            continue;
        size_t k = 7;
        while (k < len - 3 && s[k] >= '0' && s[k] <= '9')
            k++;
        if (k != len - 3)
            continue;
        if (*n == cap) {
            cap = cap ? 2 * cap : 16;
            uint64_t *c = realloc(*cycles, cap * sizeof *c);
            if (!c) {
                closedir(d);
                return -1;
            }
            *cycles = c;
        }
        uint64_t v = strtoull(s + 7, NULL, 10), *c = *cycles;
        size_t q = (*n)++;
        while (q > 0 && c[q - 1] > v) {
            c[q] = c[q - 1];
            q--;
        }
        c[q] = v;
    }
    closedir(d);
    return 0;
}

static int analyze_hires(struct dem_analysis *a, const char *traj)
{
    uint64_t *cycles;
    size_t n;
    if (list_hires(traj, &cycles, &n)) {
        fprintf(stderr, "demq-engine analyze: cannot list '%s': %s\n", traj, strerror(errno));
        return DEMQ_EXIT_INTERNAL;
    }
    int rc = 0;
    for (size_t k = 0; !rc && k < n; k++) {
        char name[32], path[PATH_MAX]; /* the name the job writes (job/record.c): six digits */
        snprintf(name, sizeof name, "hires-c%06llu.h5", (unsigned long long)cycles[k]);
        if (demq_path_join(path, sizeof path, traj, name)) {
            rc = dem_cli_fail(DEMQ_EXIT_USAGE, "analyze", "path too long: '%s'", traj);
            break;
        }
        struct dem_trajread r;
        int err = dem_trajread_open_file(&r, path);
        if (err) {
            fprintf(stderr, "demq-engine analyze: %s\n", r.errmsg);
            rc = err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
            break;
        }
        err = dem_analysis_hires(a, &r, cycles[k]);
        dem_trajread_close(&r);
        if (err) {
            fprintf(stderr, "demq-engine analyze: '%s': %s\n", path, a->errmsg);
            rc = err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
        }
    }
    free(cycles);
    return rc;
}

/* Streams the stroboscopic frames through the analysis. */
static int analyze_strobe(struct dem_analysis *a, struct dem_trajread *r)
{
    double *pos = malloc(2 * r->n * sizeof *pos);
    if (!pos) {
        fprintf(stderr, "demq-engine analyze: out of memory\n");
        return DEMQ_EXIT_INTERNAL;
    }
    int rc = 0;
    for (uint64_t t = 0; !rc && t < r->n_frames; t++) {
        struct dem_frame f;
        int err = dem_trajread_frame(r, t, pos, &f);
        if (err) {
            fprintf(stderr, "demq-engine analyze: %s\n", r->errmsg);
            rc = err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
        } else if (f.cycle != t) {
            fprintf(stderr, "demq-engine analyze: frame %llu of the trajectory is cycle %llu\n",
                    (unsigned long long)t, (unsigned long long)f.cycle);
            rc = DEMQ_EXIT_DATAERR;
        } else if ((err = dem_analysis_frame(a, t, pos, &f))) {
            fprintf(stderr, "demq-engine analyze: frame %llu: %s\n", (unsigned long long)t,
                    a->errmsg);
            rc = err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
        }
    }
    free(pos);
    return rc;
}

static json_t *summary(const struct dem_analysis *a, const char *dir, int is_complete, double wall)
{
    json_t *notes = json_array();
    if (a->n_seen < 2)
        json_array_append_new(notes, json_string("one frame: no displacement"));
    if (a->n_seen < 2 * a->o.t_f)
        json_array_append_new(notes, json_string("fewer than 2 t_f frames: no coarse-grained "
                                                 "displacement, clustering level or map"));
    if (a->gs_cycles == 0)
        json_array_append_new(notes, json_string("no cycle after the transient: G_s empty"));
    else if (!a->has_fit)
        json_array_append_new(notes, json_string("G_s tail too short for the exponential fit"));
    if (!is_complete)
        json_array_append_new(notes, json_string("job not finished: complete segments only"));
    json_t *o = json_pack(
        "{s:s, s:s, s:I, s:I, s:b, s:I, s:o, s:o, s:o, s:I, s:I, s:f, s:o}", "command", "analyze",
        "job_dir", dir, "n_frames", (json_int_t)a->n_seen, "n_mobile", (json_int_t)a->n_mobile,
        "is_complete", is_complete, "gs_cycles", (json_int_t)a->gs_cycles, "xi",
        a->has_fit ? json_real(a->fit.xi) : json_null(), "cluster_late",
        isfinite(a->cluster_late) ? json_real(a->cluster_late) : json_null(), "phi_last",
        isfinite(a->phi[a->n_seen - 1]) ? json_real(a->phi[a->n_seen - 1]) : json_null(), "n_hires",
        (json_int_t)a->n_hires, "n_voronoi_frames", (json_int_t)a->n_vor, "wall_s", wall, "notes",
        notes);
    /* the tail estimator of G_s (vanhove.c), with and without rattlers */
    json_object_set_new(o, "xi_ml", isfinite(a->ml.xi) ? json_real(a->ml.xi) : json_null());
    json_object_set_new(o, "xi_ml_no_rattlers",
                        isfinite(a->ml_nr.xi) ? json_real(a->ml_nr.xi) : json_null());
    return o;
}

/* The files of the job directory analyze reads and writes (schema/job.md). */
struct analyze_paths {
    char traj[PATH_MAX], out[PATH_MAX], csv[PATH_MAX], done[PATH_MAX];
};

static int make_paths(const char *dir, struct analyze_paths *p)
{
    if (demq_path_join(p->traj, PATH_MAX, dir, DEMQ_JOB_TRAJ) ||
        demq_path_join(p->out, PATH_MAX, dir, DEMQ_JOB_ANALYSIS) ||
        demq_path_join(p->csv, PATH_MAX, dir, DEMQ_JOB_ANALYSIS_CSV) ||
        demq_path_join(p->done, PATH_MAX, dir, DEMQ_JOB_RESULT))
        return dem_cli_fail(DEMQ_EXIT_USAGE, "analyze", "path too long: '%s'", dir);
    return 0;
}

static int run(const struct analyze_opts *o, const struct analyze_paths *paths,
               struct dem_trajread *r)
{
    const char *dir = o->job_dir, *traj = paths->traj, *out = paths->out, *csv = paths->csv,
               *done = paths->done;
    const double t0 = dem_clock_wall_s();
    const double gamma = r->param[DEM_TRAJ_GAMMA], L = r->param[DEM_TRAJ_L],
                 xc = r->param[DEM_TRAJ_XC];
    struct dem_analysis a;
    int err = dem_analysis_init(&a, &o->a, r->n, r->radius, r->boundary, r->n_frames, gamma, L, xc);
    if (err) {
        fprintf(stderr, "demq-engine analyze: '%s': %s\n", traj, a.errmsg);
        return err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL : DEMQ_EXIT_DATAERR;
    }
    a.mu = r->param[DEM_TRAJ_MU]; /* the rattler rule of G_s without rattlers */
    int rc = analyze_strobe(&a, r);
    if (!rc)
        rc = analyze_hires(&a, traj);
    if (!rc && (err = dem_analysis_finish(&a))) {
        fprintf(stderr, "demq-engine analyze: %s\n", a.errmsg);
        rc = DEMQ_EXIT_INTERNAL;
    }
    struct stat st;
    const int is_complete = stat(done, &st) == 0;
    if (!rc && ((err = dem_analysis_write(&a, out, r->param, is_complete)) ||
                (err = dem_analysis_write_csv(&a, csv)))) {
        fprintf(stderr, "demq-engine analyze: %s\n", a.errmsg);
        rc = DEMQ_EXIT_INTERNAL;
    }
    if (!rc)
        rc = dem_cli_print_json(summary(&a, dir, is_complete, dem_clock_wall_s() - t0));
    dem_analysis_release(&a);
    return rc;
}

int dem_cmd_analyze(int argc, char **argv)
{
    struct analyze_opts o;
    int rc = parse(argc, argv, &o);
    if (rc)
        return rc == DEM_CLI_HELP ? 0 : rc;
    struct stat st;
    if (stat(o.job_dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "demq-engine analyze: no job directory '%s'\n", o.job_dir);
        return DEMQ_EXIT_NOINPUT;
    }
    static struct analyze_paths paths;
    rc = make_paths(o.job_dir, &paths);
    if (rc)
        return rc;
    const char *traj = paths.traj;
    struct dem_trajread r;
    int err = dem_trajread_open(&r, traj, "strobe");
    if (err) {
        fprintf(stderr, "demq-engine analyze: %s\n", r.errmsg);
        return r.is_missing        ? DEMQ_EXIT_NOINPUT
               : err == DEM_ENOMEM ? DEMQ_EXIT_INTERNAL
                                   : DEMQ_EXIT_DATAERR;
    }
    if (!(r.param[DEM_TRAJ_GAMMA] > 0.0) || !(r.param[DEM_TRAJ_L] > 0.0) ||
        !isfinite(r.param[DEM_TRAJ_XC])) {
        fprintf(stderr,
                "demq-engine analyze: '%s': the trajectory lacks the parameters gamma, L "
                "and xc\n",
                traj);
        dem_trajread_close(&r);
        return DEMQ_EXIT_DATAERR;
    }
    rc = run(&o, &paths, &r);
    dem_trajread_close(&r);
    return rc;
}
