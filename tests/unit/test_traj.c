/* test_traj.c - the trajectory writer and reader (io/traj.c, io/trajread.c;
 * schema/trajectory.md): frames written in segments read back bit for bit (unwrapped positions,
 * every scalar, the parameters), in any order; pending frames set back (what a checkpoint does)
 * write the same files; one-file trajectories; unfinished writes (.tmp) are ignored; a missing
 * segment, other disks, no directory and no file are errors; the same frames give the same
 * bytes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "dem.h"

#define N 10
#define N_FRAMES 7

static char root[64];

/* N disks in a box of 20 x 30, with image counters, two driven */
static void make_system(struct dem_system *s)
{
    dem_system_init(s, N);
    s->box = (struct dem_box){0.0, 0.0, 20.0, 30.0};
    for (size_t i = 0; i < N; i++) {
        s->x[i] = 1.5 * (double)i + 0.25;
        s->y[i] = 2.0 * (double)i + 0.125;
        s->r[i] = i % 2 ? 1.4 : 1.0;
        s->id[i] = (int64_t)(100 + i);
        s->is_driven[i] = i < 2;
        s->ix[i] = (int32_t)i - 3;
        s->iy[i] = 1 - (int32_t)i;
    }
}

/* Frame k: the disks moved, distinct scalars (frame 0 without Dx2: NaN) */
static void frame_k(struct dem_system *s, struct dem_frame *f, size_t k)
{
    for (size_t i = 0; i < N; i++) {
        s->x[i] = fmod(s->x[i] + 0.3 * (double)k, s->box.lx);
        s->ix[i] += (int32_t)(k % 2);
    }
    const double t = (double)k;
    *f = (struct dem_frame){.step = 1000 * k,
                            .cycle = k,
                            .time = 12.5 * t,
                            .gamma = 0.0,
                            .L = 20.0,
                            .H = 30.0 - 0.01 * t,
                            .phi = 0.8 + 1e-3 * t,
                            .pressure = 4e-3 + 1e-5 * t,
                            .pressure_mean = 4e-3 - 1e-5 * t,
                            .sigma_xy = -1e-4 * t,
                            .z = 3.5 + 0.1 * t,
                            .rattler_fraction = 0.05,
                            .dx2 = k ? 0.01 * t : NAN};
}

static void unwrapped(const struct dem_system *s, double *pos)
{
    for (size_t i = 0; i < N; i++) {
        pos[2 * i] = s->x[i] + (double)s->ix[i] * s->box.lx;
        pos[2 * i + 1] = s->y[i] + (double)s->iy[i] * s->box.ly;
    }
}

static const double param[3] = {0.1, 0.05, 7.0}; /* mu, gamma, seed */

/* Writes N_FRAMES frames into dir/PREFIX, per_segment a file; keeps what it wrote. */
static int write_series(const char *dir, const char *prefix, size_t per_segment,
                        double want_pos[N_FRAMES][2 * N], struct dem_frame want[N_FRAMES])
{
    struct dem_system s;
    make_system(&s);
    struct dem_traj t;
    int rc = dem_traj_open(&t, dir, prefix, &s, per_segment);
    t.n_params = 3;
    t.param_names = dem_traj_param_names;
    t.param_values = param;
    for (size_t k = 0; !rc && k < N_FRAMES; k++) {
        frame_k(&s, &want[k], k);
        unwrapped(&s, want_pos[k]);
        rc = dem_traj_add(&t, &s, &want[k]);
    }
    if (!rc)
        rc = dem_traj_flush(&t);
    if (rc)
        printf("  writing '%s/%s': %s\n", dir, prefix, t.errmsg);
    dem_traj_release(&t);
    dem_system_release(&s);
    return rc;
}

static int same_frame(const struct dem_frame *a, const struct dem_frame *b)
{
    return memcmp(a, b, sizeof *a) == 0; /* NaN included: the same bits */
}

static void check_series(struct dem_trajread *r, double want_pos[N_FRAMES][2 * N],
                         const struct dem_frame want[N_FRAMES])
{
    CHECK(r->n == N && r->n_frames == N_FRAMES);
    CHECK(r->radius[1] == 1.4 && r->boundary[0] == 1 && r->boundary[2] == 0);
    CHECK(r->param[DEM_TRAJ_MU] == 0.1 && r->param[DEM_TRAJ_SEED] == 7.0);
    CHECK(isnan(r->param[DEM_TRAJ_L])); /* not written */
    int ok = 1;
    for (size_t q = 0; q < N_FRAMES; q++) {
        const size_t t = (q * 5) % N_FRAMES; /* 0 5 3 1 6 4 2: segments in any order */
        double pos[2 * N];
        struct dem_frame f;
        ok &= dem_trajread_frame(r, t, pos, &f) == DEM_OK &&
              memcmp(pos, want_pos[t], sizeof pos) == 0 && same_frame(&f, &want[t]);
    }
    CHECK(ok);
    CHECK(dem_trajread_frame(r, N_FRAMES, NULL, NULL) == DEM_EINVAL);
}

static void test_segments(void)
{
    static double pos[N_FRAMES][2 * N];
    struct dem_frame want[N_FRAMES];
    char dir[128], path[256];
    snprintf(dir, sizeof dir, "%s/seg", root);
    CHECK(mkdir(dir, 0777) == 0);
    CHECK(write_series(dir, "strobe", 3, pos, want) == DEM_OK);
    for (int first = 0; first < N_FRAMES; first += 3) {
        snprintf(path, sizeof path, "%s/strobe-%06d.h5", dir, first);
        CHECK(access(path, R_OK) == 0);
    }
    /* an unfinished write is not part of the series */
    snprintf(path, sizeof path, "%s/strobe-000009.h5.tmp", dir);
    FILE *fp = fopen(path, "w");
    if (fp)
        fclose(fp);
    struct dem_trajread r;
    CHECK(dem_trajread_open(&r, dir, "strobe") == DEM_OK);
    check_series(&r, pos, want);
    dem_trajread_close(&r);

    /* the same frames again, the last two set back as a checkpoint would: the same bytes */
    char again[128];
    snprintf(again, sizeof again, "%s/again", root);
    CHECK(mkdir(again, 0777) == 0);
    static double pos2[N_FRAMES][2 * N];
    struct dem_frame want2[N_FRAMES];
    CHECK(write_series(again, "strobe", 3, pos2, want2) == DEM_OK);
    struct dem_system s;
    make_system(&s);
    struct dem_traj t;
    CHECK(dem_traj_open(&t, again, "strobe", &s, 3) == DEM_OK);
    t.n_params = 3;
    t.param_names = dem_traj_param_names;
    t.param_values = param;
    t.n_committed = 6;
    CHECK(dem_traj_set_pending(&t, pos[6], &want[6], 1) == DEM_OK && dem_traj_flush(&t) == 0);
    dem_traj_release(&t);
    dem_system_release(&s);
    char cmd[400];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && for f in strobe-*.h5; do cmp -s $f '%s'/$f || exit 1; done", dir, again);
    CHECK(system(cmd) == 0);

    /* a segment missing in the middle */
    snprintf(path, sizeof path, "%s/strobe-000003.h5", again);
    CHECK(unlink(path) == 0);
    CHECK(dem_trajread_open(&r, again, "strobe") == DEM_EFORMAT);
    CHECK(strstr(r.errmsg, "a segment is missing") != NULL);
    NOTE("%s", r.errmsg);
}

static void test_one_file_and_errors(void)
{
    static double pos[N_FRAMES][2 * N];
    struct dem_frame want[N_FRAMES];
    char dir[128], path[256];
    snprintf(dir, sizeof dir, "%s/one", root);
    CHECK(mkdir(dir, 0777) == 0);
    CHECK(write_series(dir, "hires-c000001", 0, pos, want) == DEM_OK);
    snprintf(path, sizeof path, "%s/hires-c000001.h5", dir);
    struct dem_trajread r;
    CHECK(dem_trajread_open_file(&r, path) == DEM_OK);
    check_series(&r, pos, want);
    dem_trajread_close(&r);

    /* other disks in a later segment */
    struct dem_system s;
    make_system(&s);
    struct dem_traj t;
    struct dem_frame f;
    frame_k(&s, &f, 0);
    snprintf(dir, sizeof dir, "%s/mixed", root);
    CHECK(mkdir(dir, 0777) == 0);
    CHECK(dem_traj_open(&t, dir, "strobe", &s, 1) == DEM_OK && dem_traj_add(&t, &s, &f) == 0);
    dem_traj_release(&t);
    s.r[3] = 1.2;
    CHECK(dem_traj_open(&t, dir, "strobe", &s, 1) == DEM_OK);
    t.n_committed = 1;
    CHECK(dem_traj_add(&t, &s, &f) == DEM_OK);
    dem_traj_release(&t);
    dem_system_release(&s);
    CHECK(dem_trajread_open(&r, dir, "strobe") == DEM_EFORMAT);
    CHECK(strstr(r.errmsg, "not the same disks") != NULL);

    /* no directory, no file */
    snprintf(dir, sizeof dir, "%s/nowhere", root);
    CHECK(dem_trajread_open(&r, dir, "strobe") == DEM_EINVAL && r.is_missing);
    snprintf(dir, sizeof dir, "%s/empty", root);
    CHECK(mkdir(dir, 0777) == 0);
    CHECK(dem_trajread_open(&r, dir, "strobe") == DEM_EINVAL && r.is_missing);
    NOTE("%s", r.errmsg);
    /* a frame of other disks is refused by the writer */
    make_system(&s);
    CHECK(dem_traj_open(&t, dir, "strobe", &s, 1) == DEM_OK);
    t.n = N - 1;
    CHECK(dem_traj_add(&t, &s, &f) == DEM_EINVAL);
    dem_traj_release(&t);
    dem_system_release(&s);
}

int main(void)
{
    snprintf(root, sizeof root, "/tmp/dq.XXXXXX");
    if (!mkdtemp(root)) {
        perror("mkdtemp");
        return 1;
    }
    test_segments();
    test_one_file_and_errors();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (check_n_failed == 0 && system(cmd) != 0)
        printf("  could not remove '%s'\n", root);
    return CHECK_SUMMARY();
}
