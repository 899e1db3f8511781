/* test_lammps_data.c - the LAMMPS data file reader and writer: a written file reads back to
 * the same bits, and every kind of malformed file is refused with a message that names the
 * file and the line. Works in a mkdtemp directory. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dem.h"

static char dir[] = "/tmp/dq.XXXXXX";

static void write_text(const char *path, const char *text)
{
    FILE *fp = fopen(path, "w");
    CHECK(fp != NULL);
    if (fp) {
        fputs(text, fp);
        fclose(fp);
    }
}

static const char good_head[] = "title line\n\n"
                                "2 atoms\n2 atom types\n\n"
                                "0 20 xlo xhi\n0 20 ylo yhi\n-0.5 0.5 zlo zhi\n\n";

/* Reads text as a data file; returns the code and leaves the message in msg. */
static int read_text(const char *text, char *msg, size_t size)
{
    char path[64];
    snprintf(path, sizeof path, "%s/case.data", dir);
    write_text(path, text);
    struct dem_system s;
    int rc = dem_lammps_read(&s, path);
    snprintf(msg, size, "%s", s.errmsg);
    if (!rc)
        dem_system_release(&s);
    return rc;
}

static void expect_error(const char *body, const char *line_tag, const char *what)
{
    char text[2048], msg[512];
    snprintf(text, sizeof text, "%s%s", good_head, body);
    int rc = read_text(text, msg, sizeof msg);
    CHECK_EQ_INT(rc, DEM_EFORMAT);
    int ok = strstr(msg, "case.data:") && strstr(msg, line_tag) && strstr(msg, what);
    if (!ok)
        printf("  message was: '%s' (want '%s' and '%s')\n", msg, line_tag, what);
    CHECK(ok);
}

static void round_trip(void)
{
    struct dem_system a, b;
    struct dem_law law;
    dem_law_paper(&law, 0.1);
    CHECK_EQ_INT(dem_pack_dense(&a, 300, 0.84, 3, &law, 0.3), DEM_OK);
    struct dem_rng g;
    dem_rng_seed(&g, 5);
    for (size_t i = 0; i < a.n; i++) {
        a.vx[i] = dem_rng_uniform(&g) - 0.5;
        a.vy[i] = 1e-9 * (dem_rng_uniform(&g) - 0.5);
        a.w[i] = 1e3 * (dem_rng_uniform(&g) - 0.5);
        a.ix[i] = (int32_t)(i % 5) - 2;
        a.id[i] = 1000 + 7 * (int64_t)i;
    }
    char path[64];
    snprintf(path, sizeof path, "%s/rt.data", dir);
    CHECK_EQ_INT(dem_lammps_write(&a, path), DEM_OK);
    CHECK_EQ_INT(dem_lammps_read(&b, path), DEM_OK);
    CHECK_EQ_INT(b.n, a.n);
    int same = b.n == a.n;
    for (size_t i = 0; same && i < a.n; i++)
        same = a.x[i] == b.x[i] && a.y[i] == b.y[i] && a.vx[i] == b.vx[i] && a.vy[i] == b.vy[i] &&
               a.w[i] == b.w[i] && a.r[i] == b.r[i] && a.ix[i] == b.ix[i] && a.iy[i] == b.iy[i] &&
               a.id[i] == b.id[i] && a.type[i] == b.type[i];
    CHECK(same);
    CHECK(memcmp(&a.box, &b.box, sizeof a.box) == 0);
    /* no temporary file is left behind */
    char tmp[80];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    CHECK(access(tmp, F_OK) != 0);
    dem_system_release(&a);
    dem_system_release(&b);
    unlink(path);
}

int main(void)
{
    CHECK(mkdtemp(dir) != NULL);
    round_trip();

    char msg[512];
    char text[2048];
    /* a minimal good file, with comments, a Masses section and velocities in another order */
    snprintf(text, sizeof text,
             "%sMasses\n\n1 3.14\n2 6.1\n\nAtoms # sphere\n\n"
             "7 1 2.0 1.0 5 5 0  # a comment\n3 2 2.8 1.0 9.5 5 0 1 -1 0\n\n"
             "Velocities\n\n3 0.5 0 0 0 0 0.25\n7 -1 2 0 0 0 0\n",
             good_head);
    CHECK_EQ_INT(read_text(text, msg, sizeof msg), DEM_OK);
    {
        struct dem_system s;
        char path[64];
        snprintf(path, sizeof path, "%s/case.data", dir);
        CHECK_EQ_INT(dem_lammps_read(&s, path), DEM_OK);
        CHECK(s.n == 2 && s.id[1] == 3 && s.r[1] == 1.4 && s.vx[1] == 0.5 && s.w[1] == 0.25 &&
              s.ix[1] == 1 && s.iy[1] == -1 && s.vy[0] == 2.0);
        CHECK(s.box.lx == 20.0 && s.box.xlo == 0.0);
        dem_system_release(&s);
    }

    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n", ":12:", "ends after 1 of 2");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 5 x 0\n", ":13:", "coordinate 'x'");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 5 5\n", ":13:", "6 fields");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n1 1 2.0 1.0 9 5 0\n", ":", "appears twice");
    expect_error("Atoms\n\n1 1 -2.0 1.0 5 5 0\n2 1 2.0 1.0 9 5 0\n", ":12:", "diameter");
    expect_error("Atoms\n\n1 3 2.0 1.0 5 5 0\n2 1 2.0 1.0 9 5 0\n", ":12:", "atom type");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0.5\n2 1 2.0 1.0 9 5 0\n", ":12:", "2D");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 9 5 0\n\nVelocities\n\n"
                 "1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n",
                 ":18:", "not in the Atoms");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 9 5 0\n\nBonds\n\n1 1 1 2\n",
                 ":15:", "unexpected line 'Bonds'");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 9 5 0\n\nVelocities\n\n"
                 "1 0 0 0.1 0 0 0\n2 0 0 0 0 0 0\n",
                 ":17:", "vz");
    expect_error("Atoms\n\n1 1 2.0 1.0 5 5 0\n2 1 2.0 1.0 9 1e999 0\n", ":13:", "coordinate");

    /* header problems */
    CHECK_EQ_INT(read_text("t\n\n2 atoms\n0 10 xlo xhi\n\nAtoms\n\n", msg, sizeof msg),
                 DEM_EFORMAT);
    CHECK(strstr(msg, "header needs") != NULL);
    CHECK_EQ_INT(read_text("t\n\n2 atoms\n1 atom types\n0 10 xlo xhi\n0 10 ylo yhi\n"
                           "0 0 0 xy xz yz\n\nAtoms\n\n",
                           msg, sizeof msg),
                 DEM_EFORMAT);
    CHECK(strstr(msg, "triclinic") != NULL && strstr(msg, ":7:") != NULL);
    CHECK_EQ_INT(
        read_text("t\n\n2 atoms\n1 atom types\n10 0 xlo xhi\n0 10 ylo yhi\n", msg, sizeof msg),
        DEM_EFORMAT);
    CHECK(strstr(msg, "box bounds") != NULL);
    CHECK_EQ_INT(read_text("", msg, sizeof msg), DEM_EFORMAT);

    /* a missing file is an I/O error naming the file */
    struct dem_system s;
    CHECK_EQ_INT(dem_lammps_read(&s, "/nonexistent/x.data"), DEM_EIO);
    CHECK(strstr(s.errmsg, "/nonexistent/x.data") != NULL);

    char path[64];
    snprintf(path, sizeof path, "%s/case.data", dir);
    unlink(path);
    rmdir(dir);
    return CHECK_SUMMARY();
}
