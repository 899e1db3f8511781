/* test_job.c - the job as a library (libdemq-job): a job interrupted and resumed equals the
 * same job run uninterrupted, in memory (every state array, the contact history, counters,
 * pending frames: memcmp) and in its files (trajectory segments, high-resolution cycle,
 * checkpoints, packing, params.json: byte for byte). Three jobs run in lockstep on one packing
 * of 64 disks: A uninterrupted; B suspended inside its high-resolution cycle and reopened; C
 * dropped without a checkpoint (a crash) and resumed from its last cycle's checkpoint. Then the
 * params.json of a strain-length job and a resume told --strain again (issue 19). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "dem.h"
#include "same_job.h"

static char root[64];

static void set(struct demq_job_params *p, enum demq_param_id id, const char *text)
{
    char err[256];
    const struct demq_param *def = &demq_param_table[id];
    if (demq_job_params_set_text(p, def, def->option, text, err, sizeof err))
        printf("  setting %s: %s\n", def->option, err);
}

/* mu 0.1, Gamma 0.05, seed 3, N 64, I 0.05 (327 steps a quarter cycle), 3 cycles, cycle 1
 * at high resolution, 2 frames a segment */
static void job_params(struct demq_job_params *p)
{
    demq_job_params_init(p);
    set(p, DEMQ_P_MU, "0.1");
    set(p, DEMQ_P_GAMMA, "0.05");
    set(p, DEMQ_P_SEED, "3");
    set(p, DEMQ_P_N, "64");
    set(p, DEMQ_P_INERTIAL, "5e-2");
    set(p, DEMQ_P_CYCLES, "3");
    set(p, DEMQ_P_HIRES, "1");
    set(p, DEMQ_P_SEGMENT_FRAMES, "2");
}

static void opts(struct dem_job_opts *o)
{
    dem_job_opts_defaults(o);
    o->checkpoint_min_wall_s = 0.0; /* a checkpoint at every cycle's end, whatever it costs */
    o->progress_interval_s = 1e9;
}

static char *dir_of(const char *name)
{
    static char dirs[4][128];
    static int k;
    char *d = dirs[k++ % 4];
    snprintf(d, sizeof dirs[0], "%s/%s", root, name);
    return d;
}

/* Opens (and starts) the job in dir; given NULL: nothing given, as `run --job-dir DIR`. */
static int open_job(struct dem_job *j, const char *dir, const struct demq_job_params *given)
{
    struct demq_job_params none;
    struct dem_job_opts o;
    demq_job_params_init(&none);
    opts(&o);
    int rc = dem_job_open(j, dir, given ? given : &none, &o);
    if (!rc)
        rc = dem_job_start(j);
    if (rc)
        printf("  job '%s': %s\n", dir, j->errmsg);
    demq_job_params_release(&none);
    return rc;
}

static int copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb"), *out = fopen(to, "wb");
    char buf[1 << 16];
    size_t got;
    int bad = !in || !out;
    while (!bad && (got = fread(buf, 1, sizeof buf, in)) > 0)
        bad = fwrite(buf, 1, got, out) != got;
    if (in)
        fclose(in);
    if (out)
        bad |= fclose(out) != 0;
    return bad ? -1 : 0;
}

/* The bytes of a file (caller frees), or NULL. */
static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return NULL;
    fseek(fp, 0, SEEK_END);
    long len = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)len + 1);
    if (b && fread(b, 1, (size_t)len, fp) != (size_t)len) {
        free(b);
        b = NULL;
    }
    fclose(fp);
    *size = (size_t)len;
    return b;
}

static int same_file(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    unsigned char *x = slurp(a, &na), *y = slurp(b, &nb);
    const int ok = x && y && na == nb && memcmp(x, y, na) == 0;
    if (!ok)
        printf("  differs: '%s' and '%s'\n", a, b);
    free(x);
    free(y);
    return ok;
}

/* The files every finished copy of the job must have, byte for byte like A's. */
static void check_files(const char *a, const char *b, uint64_t n_quarter)
{
    static const char *const plain[] = {"params.json", "packing.h5", "traj/strobe-000000.h5",
                                        "traj/strobe-000002.h5", "traj/hires-c000001.h5"};
    char pa[256], pb[256];
    for (size_t k = 0; k < sizeof plain / sizeof plain[0]; k++) {
        snprintf(pa, sizeof pa, "%s/%s", a, plain[k]);
        snprintf(pb, sizeof pb, "%s/%s", b, plain[k]);
        CHECK(same_file(pa, pb));
    }
    /* the newest two checkpoints: the last cycle's start and the end */
    for (uint64_t c = 2; c <= 3; c++) {
        char name[64];
        demq_checkpoint_name(name, sizeof name, c * 4 * n_quarter);
        snprintf(pa, sizeof pa, "%s/checkpoints/%s", a, name);
        snprintf(pb, sizeof pb, "%s/checkpoints/%s", b, name);
        CHECK(same_file(pa, pb));
    }
}

static void finish(struct dem_job *j)
{
    CHECK(dem_job_step(j, UINT64_MAX) == DEM_OK);
    CHECK(dem_job_is_done(j));
    json_t *res = NULL;
    CHECK(dem_job_finish(j, &res) == DEM_OK);
    CHECK(res && json_integer_value(json_object_get(res, "steps")) == (json_int_t)j->s.step);
    json_decref(res);
}

/* A resumed job reaches the same state as the uninterrupted one. */
static void test_resume(void)
{
    struct demq_job_params p;
    job_params(&p);
    struct dem_job a, b, c;
    const char *da = dir_of("a"), *db = dir_of("b"), *dc = dir_of("c");
    CHECK(open_job(&a, da, &p) == DEM_OK); /* jams the packing */
    char from[256], to[256];
    snprintf(from, sizeof from, "%s/packing.h5", da);
    for (int k = 0; k < 2; k++) { /* B and C start from A's packing: the job reads it */
        const char *d = k ? dc : db;
        snprintf(to, sizeof to, "%s/packing.h5", d);
        CHECK(mkdir(d, 0777) == 0 && copy_file(from, to) == 0);
    }
    CHECK(open_job(&b, db, &p) == DEM_OK);
    CHECK(open_job(&c, dc, &p) == DEM_OK);
    CHECK(same_job(&a, &b) && same_job(&a, &c));
    const uint64_t q = a.sh.n_quarter, k1 = 4 * q + q / 2 + 7, k2 = 8 * q + 100;
    NOTE("n = %zu, %llu steps a cycle; B stops at step %llu, C at %llu", a.s.n,
         (unsigned long long)(4 * q), (unsigned long long)k1, (unsigned long long)k2);

    /* B: suspended inside the high-resolution cycle, released, opened again */
    CHECK(dem_job_step(&a, k1) == DEM_OK && dem_job_step(&b, k1) == DEM_OK);
    CHECK(a.s.step == k1 && a.is_hires_open && a.hires.n_pending > 0);
    CHECK(dem_job_suspend(&b) == DEM_OK);
    dem_job_release(&b);
    CHECK(open_job(&b, db, NULL) == DEM_OK);
    CHECK(b.s.step == k1);
    CHECK(same_job(&a, &b));

    /* C: dropped without a checkpoint past the second cycle, resumed from that cycle's */
    CHECK(dem_job_step(&c, k2) == DEM_OK);
    dem_job_release(&c);
    CHECK(open_job(&c, dc, NULL) == DEM_OK);
    CHECK(c.s.step == 8 * q);
    CHECK(dem_job_step(&c, k2 - 8 * q) == DEM_OK);
    CHECK(dem_job_step(&a, k2 - k1) == DEM_OK && dem_job_step(&b, k2 - k1) == DEM_OK);
    CHECK(same_job(&a, &b));
    CHECK(same_job(&a, &c));

    /* a cycle at a time to the end */
    CHECK(dem_job_cycle(&a) == DEM_OK && a.sh.k == 0 && a.sh.cycle == 3);
    CHECK(dem_job_cycle(&b) == DEM_OK && dem_job_cycle(&c) == DEM_OK);
    finish(&a);
    finish(&b);
    finish(&c);
    CHECK(same_job(&a, &b));
    CHECK(same_job(&a, &c));
    check_files(da, db, q);
    check_files(da, dc, q);
    CHECK(b.n_checkpoints == 2 && c.n_checkpoints == 1); /* since reopened: cycle 2, the end */
    dem_job_release(&a);
    dem_job_release(&b);
    dem_job_release(&c);

    /* a finished job is not reopened for work */
    CHECK(dem_job_open(&a, da, &p, NULL) == DEM_OK && a.is_finished);
    dem_job_release(&a);
    demq_job_params_release(&p);
}

/* params.json of a strain-length job records its strain, so that a resume told --strain again
 * (as every attempt the daemon starts is) agrees with the job; another strain conflicts. */
static void test_strain(void)
{
    struct demq_job_params p, again, other;
    job_params(&p);
    p.cycles = 0;
    p.given &= ~(1u << DEMQ_P_CYCLES);
    set(&p, DEMQ_P_STRAIN, "0.3");
    struct dem_job j;
    const char *d = dir_of("strain");
    CHECK(dem_job_open(&j, d, &p, NULL) == DEM_OK);
    CHECK(j.cycles == 2); /* ceil(0.3 / (4 x 0.05)) */
    dem_job_release(&j);
    char path[256];
    snprintf(path, sizeof path, "%s/params.json", d);
    json_t *file = json_load_file(path, 0, NULL);
    CHECK(json_real_value(json_object_get(file, "strain")) == 0.3);
    CHECK(json_integer_value(json_object_get(file, "cycles")) == 2);
    json_decref(file);

    demq_job_params_init(&again);
    set(&again, DEMQ_P_STRAIN, "0.3");
    set(&again, DEMQ_P_GAMMA, "0.05");
    CHECK(dem_job_open(&j, d, &again, NULL) == DEM_OK && j.is_existing && j.cycles == 2);
    dem_job_release(&j);

    demq_job_params_init(&other);
    set(&other, DEMQ_P_STRAIN, "0.4");
    CHECK(dem_job_open(&j, d, &other, NULL) == DEM_EINVAL);
    CHECK(strstr(j.errmsg, "--strain 0.40000000000000002 conflicts with the job's strain = 0.29"));
    NOTE("%s", j.errmsg);
    dem_job_release(&j);
    demq_job_params_release(&p);
    demq_job_params_release(&again);
    demq_job_params_release(&other);
}

/* Bad input: a conflicting value, a missing packing, a cycle outside the run. */
static void test_refusals(void)
{
    struct demq_job_params p;
    struct dem_job j;
    job_params(&p);
    set(&p, DEMQ_P_PACKING, "/nonexistent/p.h5");
    CHECK(dem_job_open(&j, dir_of("nopacking"), &p, NULL) == DEM_ENOINPUT);
    dem_job_release(&j);
    demq_job_params_release(&p);

    job_params(&p);
    set(&p, DEMQ_P_HIRES, "5");
    CHECK(dem_job_open(&j, dir_of("hires"), &p, NULL) == DEM_EINVAL);
    CHECK(strstr(j.errmsg, "hires cycle 5 is not in the run"));
    dem_job_release(&j);
    demq_job_params_release(&p);

    demq_job_params_init(&p);
    set(&p, DEMQ_P_GAMMA, "0.1");
    CHECK(dem_job_open(&j, dir_of("a"), &p, NULL) == DEM_EINVAL);
    CHECK(strstr(j.errmsg, "--gamma 0.10000000000000001 conflicts with the job's gamma"));
    dem_job_release(&j);
    demq_job_params_release(&p);
    struct stat st;
    CHECK(stat(dir_of("nopacking"), &st) != 0 && stat(dir_of("hires"), &st) != 0);
}

int main(void)
{
    snprintf(root, sizeof root, "/tmp/dq.XXXXXX");
    if (!mkdtemp(root)) {
        perror("mkdtemp");
        return 1;
    }
    test_resume();
    test_strain();
    test_refusals();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (check_n_failed == 0 && system(cmd) != 0)
        printf("  could not remove '%s'\n", root);
    return CHECK_SUMMARY();
}
