/* fuzz_packing.c - libFuzzer target: whatever bytes, as a configuration read from a file:
 * packing files (engine/io/packing.c, h5.c and HDF5 itself): its seeds are
 * a packing demq-engine wrote and hostile shapes (hostile_packing.py). The format is picked by the
 * first bytes, so either target reaches both readers; the seeds steer it (fuzz_config.h). */
#include "fuzz_config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    return fuzz_one(data, size);
}
