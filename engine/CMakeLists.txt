# libdemq-engine (physics, packings, file formats) and demq-engine, its command line.
set(DEMQ_ENGINE_SOURCES
  core/error.c core/law.c core/rng.c core/system.c core/neigh.c core/contact.c
  core/integrate.c core/observe.c core/pack.c core/contact_avx512.c
  protocol/jam.c protocol/shear.c
  io/lammps.c io/file.c io/h5.c io/packing.c io/traj.c io/trajread.c
  analysis/voronoi.c analysis/d2min.c analysis/stats.c analysis/vanhove.c analysis/cluster.c
  analysis/analysis.c analysis/sweep.c)
add_library(demq-engine-lib STATIC ${DEMQ_ENGINE_SOURCES})
# The AVX-512 contact kernel is compiled for AVX-512 (F, DQ, BW, VL) and chosen at run time
# from the CPU (contact.c); everything else stays x86-64 baseline.
include(CheckCCompilerFlag)
check_c_compiler_flag("-mavx512f -mavx512dq -mavx512bw -mavx512vl" DEMQ_CC_AVX512)
if(DEMQ_CC_AVX512)
  set_source_files_properties(core/contact_avx512.c PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512bw;-mavx512vl"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX512)
endif()
set_target_properties(demq-engine-lib PROPERTIES OUTPUT_NAME demq-engine)
target_include_directories(demq-engine-lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_SOURCE_DIR}/core ${CMAKE_CURRENT_SOURCE_DIR}/io)
target_compile_options(demq-engine-lib PRIVATE ${DEMQ_ENGINE_FLAGS})
target_include_directories(demq-engine-lib PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine-lib PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine-lib PUBLIC ${HDF5_C_LIBRARIES} OpenMP::OpenMP_C m)

add_executable(demq-engine cli/main.c cli/cmd_integrate.c cli/cmd_bench.c cli/cmd_jam.c
  job/job.c job/ckpt.c cli/cmd_analyze.c cli/cmd_sweep.c)
target_include_directories(demq-engine PRIVATE cli job)
target_compile_options(demq-engine PRIVATE ${DEMQ_ENGINE_FLAGS})
target_compile_definitions(demq-engine PRIVATE
  DEMQ_BUILD_FLAGS="${DEMQ_ENGINE_FLAGS_STRING}")
target_include_directories(demq-engine PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine PRIVATE demq-engine-lib PkgConfig::JANSSON ZLIB::ZLIB)
