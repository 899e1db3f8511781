/* fuzz_lammps.c - libFuzzer target: whatever bytes, as a configuration read from a file:
 * LAMMPS data files (engine/io/lammps.c): its seeds are
 * data files demq-engine wrote, shortened and hand-made malformed ones. The format is picked by the
 * first bytes, so either target reaches both readers; the seeds steer it (fuzz_config.h). */
#include "fuzz_config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    return fuzz_one(data, size);
}
