/* clock.c - the engine's one clock: seconds on the monotonic clock, for the cost split of a run
 * and the commands' wall times. No result ever depends on it. */
#include <time.h>

#include "dem_core.h"

double dem_clock_wall_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
