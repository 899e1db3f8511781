/* test_ckpt.c - the checkpoints of a job (job/ckpt.c, schema/checkpoint.md): a round trip
 * restores every field bit for bit; a damaged file (truncated, a flipped byte, no header,
 * another job's) is refused, set aside as .damaged and the previous one used; and the field
 * table is complete: every dataset of /state is read back and covered by the state's checksum
 * (each one altered in turn, with the file's own checksum made right again, is refused). */
#include <dirent.h>
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "check.h"
#include "dem.h"
#include "job_internal.h"
#include "same_job.h"

static char root[64], notes[16384]; /* what the jobs noted since it was last cleared */

static void on_note(const char *msg)
{
    const size_t len = strlen(notes);
    snprintf(notes + len, sizeof notes - len, "%s%s", len ? "; " : "", msg);
}

static void set(struct demq_job_params *p, enum demq_param_id id, const char *text)
{
    char err[256];
    const struct demq_param *def = &demq_param_table[id];
    if (demq_job_params_set_text(p, def, def->option, text, err, sizeof err))
        printf("  setting %s: %s\n", def->option, err);
}

static int open_job(struct dem_job *j, const char *dir, int is_new)
{
    struct demq_job_params p;
    demq_job_params_init(&p);
    if (is_new) {
        set(&p, DEMQ_P_MU, "0.5");
        set(&p, DEMQ_P_GAMMA, "0.1");
        set(&p, DEMQ_P_SEED, "4");
        set(&p, DEMQ_P_N, "64");
        set(&p, DEMQ_P_INERTIAL, "5e-2");
        set(&p, DEMQ_P_CYCLES, "2");
        set(&p, DEMQ_P_HIRES, "0");
        set(&p, DEMQ_P_SEGMENT_FRAMES, "3");
    }
    struct dem_job_opts o;
    dem_job_opts_defaults(&o);
    o.checkpoint_min_wall_s = 1e9; /* only the checkpoints the test writes */
    o.progress_interval_s = 1e9;
    o.note = on_note;
    int rc = dem_job_open(j, dir, &p, &o);
    demq_job_params_release(&p);
    if (rc)
        printf("  job '%s': %s\n", dir, j->errmsg);
    return rc;
}

static void path_in(char *out, size_t size, const char *dir, const char *sub, uint64_t step)
{
    char name[64];
    demq_checkpoint_name(name, sizeof name, step);
    snprintf(out, size, "%s/%s/%s", dir, sub, name);
}

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : -1;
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

/* A job dir holding only params.json and the one checkpoint file `from`. */
static void make_copy(const char *job, const char *dir, const char *from, uint64_t step)
{
    char cmd[512], path[256];
    snprintf(cmd, sizeof cmd,
             "rm -rf '%s' && mkdir -p '%s/checkpoints' && cp '%s/params.json' '%s'", dir, dir, job,
             dir);
    if (system(cmd) != 0)
        printf("  cannot make '%s'\n", dir);
    path_in(path, sizeof path, dir, "checkpoints", step);
    CHECK(copy_file(from, path) == 0);
}

/* The user block again after an edit: size and CRC-32 of everything after it (ckpt.c's). */
static void reseal(const char *path)
{
    FILE *fp = fopen(path, "r+b");
    if (!fp)
        return;
    fseek(fp, 0, SEEK_END);
    const long size = ftell(fp);
    unsigned char *b = malloc((size_t)size);
    fseek(fp, 0, SEEK_SET);
    if (b && fread(b, 1, (size_t)size, fp) == (size_t)size) {
        uLong crc = crc32_z(crc32(0L, Z_NULL, 0), b + 512, (size_t)size - 512);
        char ub[512];
        memset(ub, 0, sizeof ub);
        snprintf(ub, sizeof ub, "demq-checkpoint user block\nsize %llu\ncrc32 %08lx\n",
                 (unsigned long long)size, (unsigned long)crc);
        fseek(fp, 0, SEEK_SET);
        fwrite(ub, 1, sizeof ub, fp);
    }
    free(b);
    fclose(fp);
}

/* Flips the low bit of the first byte of dataset /state/name: 0, or -1 if it has no data. */
static int alter(const char *path, const char *name)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    char full[160];
    snprintf(full, sizeof full, "/state/%s", name);
    hid_t d = H5Dopen2(f, full, H5P_DEFAULT);
    hid_t t = H5Dget_type(d), sp = H5Dget_space(d);
    const size_t bytes = H5Tget_size(t) * (size_t)H5Sget_simple_extent_npoints(sp);
    int rc = -1;
    unsigned char *buf = malloc(bytes + 1);
    if (bytes && buf && H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0) {
        buf[0] ^= 1;
        rc = H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0 ? 0 : -1;
    }
    free(buf);
    H5Sclose(sp);
    H5Tclose(t);
    H5Dclose(d);
    H5Fclose(f);
    return rc;
}

struct names {
    size_t n;
    char name[128][64];
};

/* The names of the links in /state (HDF5 1.10 and later). */
static void list_state(const char *path, struct names *l)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t g = H5Gopen2(f, "/state", H5P_DEFAULT);
    H5G_info_t info;
    l->n = 0;
    if (g >= 0 && H5Gget_info(g, &info) >= 0)
        for (hsize_t k = 0; k < info.nlinks && l->n < 128; k++)
            if (H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, l->name[l->n],
                                   sizeof l->name[0], H5P_DEFAULT) > 0)
                l->n++;
    H5Gclose(g);
    H5Fclose(f);
}

/* Every dataset of /state, altered in turn (the file resealed), makes the checkpoint refused
 * for its state checksum: so each is read and checked, none is written and forgotten. */
static void test_table_complete(const char *job, const char *ckpt, uint64_t step)
{
    static struct names l;
    list_state(ckpt, &l);
    size_t n_altered = 0, n_refused = 0;
    char dir[128];
    snprintf(dir, sizeof dir, "%s/altered", root);
    for (size_t k = 0; k < l.n; k++) {
        char path[256];
        make_copy(job, dir, ckpt, step);
        path_in(path, sizeof path, dir, "checkpoints", step);
        if (alter(path, l.name[k]))
            continue; /* no data (e.g. no hires frames pending) */
        reseal(path);
        n_altered++;
        struct dem_job j;
        notes[0] = 0;
        if (open_job(&j, dir, 0) == DEM_OK && dem_ckpt_resume(&j) == 0 &&
            strstr(notes, "does not match its checksum"))
            n_refused++;
        else
            printf("  altered '%s' was not refused: %s\n", l.name[k], notes);
        dem_job_release(&j);
    }
    NOTE("/state holds %zu datasets; %zu with data altered one at a time, %zu refused", l.n,
         n_altered, n_refused);
    CHECK(l.n >= 60);
    CHECK(n_altered >= 50 && n_refused == n_altered);
    /* and unaltered, resealed, the copy loads */
    struct dem_job j;
    make_copy(job, dir, ckpt, step);
    CHECK(open_job(&j, dir, 0) == DEM_OK && dem_ckpt_resume(&j) == 1);
    dem_job_release(&j);
}

static void damage_tests(const char *dir, uint64_t s1, uint64_t s2)
{
    char p1[256], p2[256], aside[300];
    path_in(p1, sizeof p1, dir, "checkpoints", s1);
    path_in(p2, sizeof p2, dir, "checkpoints", s2);
    struct dem_job j;

    /* a flipped byte in the newest: refused, set aside, the previous one used */
    FILE *fp = fopen(p2, "r+b");
    CHECK(fp != NULL);
    if (fp) {
        fseek(fp, file_size(p2) / 2, SEEK_SET);
        int c = fgetc(fp);
        fseek(fp, file_size(p2) / 2, SEEK_SET);
        fputc(c ^ 0x40, fp);
        fclose(fp);
    }
    CHECK(open_job(&j, dir, 0) == DEM_OK);
    notes[0] = 0;
    CHECK(dem_ckpt_resume(&j) == 1 && j.s.step == s1);
    NOTE("%s", notes);
    dem_job_release(&j);
    snprintf(aside, sizeof aside, "%s.damaged", p2);
    CHECK(file_size(aside) > 0 && file_size(p2) < 0);

    /* truncated: refused for its size */
    CHECK(truncate(p1, file_size(p1) - 100) == 0);
    notes[0] = 0;
    CHECK(open_job(&j, dir, 0) == DEM_OK);
    CHECK(dem_ckpt_resume(&j) == 0);
    dem_job_release(&j);
    snprintf(aside, sizeof aside, "%s.damaged", p1);
    CHECK(file_size(aside) > 0);
    CHECK(strstr(notes, "no valid checkpoint") != NULL);

    /* not a checkpoint at all */
    fp = fopen(p1, "wb");
    if (fp) {
        fputs("not a checkpoint\n", fp);
        fclose(fp);
    }
    CHECK(open_job(&j, dir, 0) == DEM_OK);
    CHECK(dem_ckpt_resume(&j) == 0);
    dem_job_release(&j);
}

int main(void)
{
    snprintf(root, sizeof root, "/tmp/dq.XXXXXX");
    if (!mkdtemp(root)) {
        perror("mkdtemp");
        return 1;
    }
    char job[128], other[128];
    snprintf(job, sizeof job, "%s/job", root);
    snprintf(other, sizeof other, "%s/other", root);
    struct dem_job a, b;
    CHECK(open_job(&a, job, 1) == DEM_OK && dem_job_start(&a) == DEM_OK);
    /* into the high-resolution cycle 0, with frames pending in both writers */
    const uint64_t s1 = a.sh.n_quarter + 11, s2 = 3 * a.sh.n_quarter + 5;
    CHECK(dem_job_step(&a, s1) == DEM_OK && dem_ckpt_write(&a) == DEM_OK);
    CHECK(dem_job_step(&a, s2 - s1) == DEM_OK && dem_ckpt_write(&a) == DEM_OK);
    CHECK(a.is_hires_open && a.hires.n_pending > 1 && a.strobe.n_pending == 1);

    /* round trip: a second job opened on the directory resumes from the newest */
    CHECK(open_job(&b, job, 0) == DEM_OK && dem_ckpt_resume(&b) == 1);
    CHECK(b.s.step == s2 && same_job(&a, &b));
    dem_job_release(&b);
    char ckpt[256];
    path_in(ckpt, sizeof ckpt, job, "checkpoints", s2);
    test_table_complete(job, ckpt, s2);

    /* another job's checkpoint (its params.json differs) is refused */
    char cmd[512];
    snprintf(cmd, sizeof cmd,
             "mkdir -p '%s/checkpoints' && sed 's/\"seed\": 4/\"seed\": 5/' "
             "'%s/params.json' > '%s/params.json'",
             other, job, other);
    CHECK(system(cmd) == 0);
    path_in(cmd, sizeof cmd, other, "checkpoints", s2);
    CHECK(copy_file(ckpt, cmd) == 0);
    notes[0] = 0;
    CHECK(open_job(&b, other, 0) == DEM_OK && dem_ckpt_resume(&b) == 0);
    CHECK(strstr(notes, "not a checkpoint of this job's parameters") != NULL);
    dem_job_release(&b);

    /* the newest two are kept */
    CHECK(dem_job_step(&a, 17) == DEM_OK && dem_ckpt_write(&a) == DEM_OK);
    path_in(cmd, sizeof cmd, job, "checkpoints", s1);
    CHECK(file_size(cmd) < 0);
    const uint64_t s3 = a.s.step;
    dem_job_release(&a);
    damage_tests(job, s2, s3);

    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (check_n_failed == 0 && system(cmd) != 0)
        printf("  could not remove '%s'\n", root);
    return CHECK_SUMMARY();
}
