# The engine in layers, each a static library that links only the layers below it:
#
#   core      libdemq-core: physics, neighbour list, contact kernels, observables (no HDF5)
#   protocol  libdemq-protocol: jamming, cyclic shear          -> core, demq-contract (n_q)
#   io        libdemq-io: packings, trajectories, LAMMPS data, durable files   -> protocol, HDF5
#             (and demq-contract: the input limits and the failure points of fault builds)
#   analysis  libdemq-analysis: observables of a trajectory, the sweep level   -> io
#   job       libdemq-job: one resumable job in its job directory     -> io, demq-contract, zlib
#   cli       demq-engine, the command line                     -> analysis, job, demq-contract
#
# demq-engine-lib is all of it behind one header (dem.h), for the tests. Every layer is compiled
# with -O3 -ffp-contract=off (never -ffast-math): a run is a pure function of its input.

function(demq_engine_layer layer)
  add_library(demq-${layer} STATIC ${ARGN})
  target_include_directories(demq-${layer} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${layer})
  target_compile_options(demq-${layer} PRIVATE ${DEMQ_ENGINE_FLAGS})
endfunction()

demq_engine_layer(core core/strerror.c core/law.c core/rng.c core/clock.c core/system.c
  core/history.c core/neigh.c core/contact.c core/contact_avx512.c core/contact_avx2.c core/integrate.c
  core/observe.c core/pack.c)
target_link_libraries(demq-core PUBLIC OpenMP::OpenMP_C m)
# The vector contact kernels are compiled for their instruction sets, AVX-512 (x86-64-v4: F,
# CD, DQ, BW, VL) and AVX2 (x86-64-v3), and chosen at run time from the CPU (contact.c);
# everything else stays x86-64 baseline. Their flags are fixed per file and come after the
# engine's, so a DEMQ_NATIVE build compiles them the same way; -mno-fma keeps every product and
# sum rounded apart (as -ffp-contract=off does), so their bits never depend on the build machine.
# (clang, which builds only the fuzzers, takes -mno-fma as "no AVX-512F" too: there
# -ffp-contract=off alone keeps the products and sums apart)
include(CheckCCompilerFlag)
set(DEMQ_NO_FMA "-mno-fma;")
if(CMAKE_C_COMPILER_ID MATCHES "Clang")
  set(DEMQ_NO_FMA "")
endif()
check_c_compiler_flag("-march=x86-64-v4" DEMQ_CC_AVX512)
if(DEMQ_CC_AVX512)
  set_source_files_properties(core/contact_avx512.c PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v4;-mtune=generic;${DEMQ_NO_FMA}-ffp-contract=off"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX512)
endif()
check_c_compiler_flag("-march=x86-64-v3" DEMQ_CC_AVX2)
if(DEMQ_CC_AVX2)
  set_source_files_properties(core/contact_avx2.c PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v3;-mtune=generic;${DEMQ_NO_FMA}-ffp-contract=off"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX2)
endif()

demq_engine_layer(protocol protocol/jam.c protocol/shear.c)
target_link_libraries(demq-protocol PUBLIC demq-core demq-contract)

demq_engine_layer(io io/h5.c io/file.c io/packing.c io/traj.c io/trajread.c io/lammps.c)
target_include_directories(demq-io PUBLIC ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-io PUBLIC ${HDF5_DEFINITIONS})
target_link_libraries(demq-io PUBLIC demq-protocol demq-contract ${HDF5_C_LIBRARIES})

demq_engine_layer(analysis analysis/voronoi.c analysis/d2min.c analysis/stats.c
  analysis/vanhove.c analysis/cluster.c analysis/analysis.c analysis/sweep.c)
target_link_libraries(demq-analysis PUBLIC demq-io)

demq_engine_layer(job job/job.c job/ckpt.c job/record.c job/jobdir.c job/joblock.c
  job/jobversion.c)
target_link_libraries(demq-job PUBLIC demq-io demq-contract PkgConfig::JANSSON PRIVATE ZLIB::ZLIB)

add_library(demq-engine-lib INTERFACE)
target_include_directories(demq-engine-lib INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(demq-engine-lib INTERFACE demq-analysis demq-job)

add_executable(demq-engine cli/main.c cli/cli.c cli/cmd_integrate.c cli/cmd_bench.c cli/cmd_jam.c
  cli/cmd_run.c cli/cmd_analyze.c cli/cmd_sweep.c)
target_compile_options(demq-engine PRIVATE ${DEMQ_ENGINE_FLAGS})
target_compile_definitions(demq-engine PRIVATE
  DEMQ_BUILD_FLAGS="${DEMQ_ENGINE_FLAGS_STRING}")
target_link_libraries(demq-engine PRIVATE demq-engine-lib demq-contract PkgConfig::JANSSON)

# Downward only, checked at build time: each layer linked whole (every object, used or not)
# with nothing but the layers below it, so a call from a layer into one above fails to link.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/link_check.c "int main(void)\n{\n    return 0;\n}\n")
foreach(layer core protocol io analysis job)
  add_executable(demq-link-${layer} ${CMAKE_CURRENT_BINARY_DIR}/link_check.c)
  target_link_libraries(demq-link-${layer} PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,demq-${layer}>")
endforeach()
