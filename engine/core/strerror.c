/* strerror.c - the engine's error codes and their messages. */
#include "dem_core.h"

const char *dem_strerror(int code)
{
    switch (code) {
    case DEM_OK:
        return "success";
    case DEM_ENOMEM:
        return "out of memory";
    case DEM_EINVAL:
        return "invalid argument";
    case DEM_EIO:
        return "input/output error";
    case DEM_EFORMAT:
        return "malformed input";
    case DEM_ENOINPUT:
        return "missing input";
    case DEM_ELOCKED:
        return "held by another process";
    case DEM_EFAIL:
        return "the computation cannot go on";
    default:
        return "unknown error";
    }
}
