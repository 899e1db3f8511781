/* fuzz_config.h - what fuzz_lammps.c and fuzz_packing.c share: each input is written to a file
 * (the readers take a path), read by dem_packing_load (LAMMPS data or HDF5 by the first
 * bytes), and what is read is set up as integrate does (the law of mu 0.5, skin 0.3: the
 * positions checked and wrapped, the neighbour list, the contact history, the first forces)
 * and advanced a few steps. A crash, a leak (ASan/LSan), undefined behaviour (UBSan: it
 * aborts), a hang or memory past -rss_limit_mb is a finding; a refusal is the expected answer
 * to a malformed file and must come with a message. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dem.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char fuzz_path[64];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static char dir[] = "/tmp/dqfuzz.XXXXXX";
    if (!mkdtemp(dir))
        abort();
    snprintf(fuzz_path, sizeof fuzz_path, "%s/input", dir);
    return 0;
}

static int fuzz_one(const uint8_t *data, size_t size)
{
    FILE *fp = fopen(fuzz_path, "wb");
    if (!fp || fwrite(data, 1, size, fp) != size || fclose(fp) != 0)
        abort();
    struct dem_system s;
    struct dem_history hist;
    const int rc = dem_packing_load(&s, fuzz_path, &hist);
    if (rc) {
        if (!s.errmsg[0]) { /* every refusal says why */
            fprintf(stderr, "refused (%d) without a message\n", rc);
            abort();
        }
        return 0;
    }
    dem_law_paper(&s.law, 0.5);
    if (dem_system_setup_history(&s, 0.3, &hist) == DEM_OK) {
        /* a few steps: the state read is one the integrator can take (at most 300 disks fit
         * in the inputs libFuzzer makes, so this stays fast) */
        dem_system_run(&s, 3);
    }
    dem_history_release(&hist);
    dem_system_release(&s);
    return 0;
}
