/* fuzz_config.h - what fuzz_lammps.c, fuzz_packing.c and fuzz_packing_fields.c share: each
 * input is written to a file (the readers take a path; fuzz_packing_fields decodes it into a
 * packing first), read by dem_packing_load (LAMMPS data or HDF5 by the first bytes), and what is
 * read is set up as integrate does (the law of mu 0.5, skin 0.3: the positions checked and wrapped,
 * the neighbour list, the contact history, the first forces) and advanced a few steps. A crash, a
 * leak (ASan/LSan), undefined behaviour (UBSan: it aborts), a hang or memory past -rss_limit_mb is
 * a finding; a refusal is the expected answer to a malformed file and must come with a message. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char fuzz_path[64];
static char fuzz_dir[] = "/tmp/dqfuzz.XXXXXX";

static void fuzz_cleanup(void)
{
    remove(fuzz_path);
    rmdir(fuzz_dir);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    if (!mkdtemp(fuzz_dir))
        abort();
    snprintf(fuzz_path, sizeof fuzz_path, "%s/input", fuzz_dir);
    atexit(fuzz_cleanup);
    return 0;
}

/* Reads the configuration at path as integrate does: 0 and s, hist to use and release
 * (fuzz_integrate), or the refusal, which must say why (then nothing is left to release). */
static int fuzz_load(struct dem_system *s, struct dem_history *hist, const char *path)
{
    const int rc = dem_packing_load(s, path, hist);
    if (rc && !s->errmsg[0]) { /* every refusal says why */
        fprintf(stderr, "refused (%d) without a message\n", rc);
        abort();
    }
    return rc;
}

/* What integrate does with it: set up with its history and advanced a few steps (at most 300
 * disks fit in the raw inputs libFuzzer makes, fuzz_packing_fields writes at most 4096, so
 * this stays fast); s and hist released (the refusal of the set-up, if any, left in
 * s->errmsg). Returns what the set-up returned. */
static int fuzz_integrate(struct dem_system *s, struct dem_history *hist)
{
    dem_law_paper(&s->law, 0.5);
    const int rc = dem_system_setup_history(s, 0.3, hist);
    if (rc == DEM_OK)
        dem_system_run(s, 3);
    dem_history_release(hist);
    dem_system_release(s);
    return rc;
}

__attribute__((unused)) static int fuzz_one(const uint8_t *data, size_t size)
{
    FILE *fp = fopen(fuzz_path, "wb");
    if (!fp || fwrite(data, 1, size, fp) != size || fclose(fp) != 0)
        abort();
    struct dem_system s;
    struct dem_history hist;
    if (fuzz_load(&s, &hist, fuzz_path) == DEM_OK)
        (void)fuzz_integrate(&s, &hist);
    return 0;
}
