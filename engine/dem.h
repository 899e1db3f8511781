/* dem.h - the engine's public headers in one: libdemq-core (dem_core.h: the physics),
 * libdemq-protocol (dem_protocol.h: jamming, cyclic shear), libdemq-io (dem_io.h: packings,
 * trajectories, LAMMPS data, durable files), libdemq-analysis (dem_analysis.h) and libdemq-job
 * (dem_job.h: one resumable job in its job directory). Each layer links only the ones below it
 * (engine/CMakeLists.txt). It knows nothing of the daemon, databases or sockets.
 */
#ifndef DEM_H
#define DEM_H

#include "dem_analysis.h"
#include "dem_core.h"
#include "dem_io.h"
#include "dem_job.h"
#include "dem_protocol.h"

#endif
