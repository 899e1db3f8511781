# libdemq-engine (physics, packings, file formats) and demq-engine, its command line.
add_library(demq-engine-lib STATIC
  error.c law.c rng.c system.c neigh.c contact.c integrate.c observe.c pack.c
  lammps_data.c file.c jam.c h5util.c packing.c shear.c traj.c voronoi.c
  d2min.c stats.c vanhove.c cluster.c trajread.c analyze.c
  sweep.c contact_avx512.c)
# The AVX-512 contact kernel is compiled for AVX-512 (F, DQ, BW, VL) and chosen at run time
# from the CPU (contact.c); everything else stays x86-64 baseline.
include(CheckCCompilerFlag)
check_c_compiler_flag("-mavx512f -mavx512dq -mavx512bw -mavx512vl" DEMQ_CC_AVX512)
if(DEMQ_CC_AVX512)
  set_source_files_properties(contact_avx512.c PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512dq;-mavx512bw;-mavx512vl"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX512)
endif()
set_target_properties(demq-engine-lib PROPERTIES OUTPUT_NAME demq-engine)
target_include_directories(demq-engine-lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(demq-engine-lib PRIVATE ${DEMQ_ENGINE_FLAGS})
target_include_directories(demq-engine-lib PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine-lib PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine-lib PUBLIC ${HDF5_C_LIBRARIES} OpenMP::OpenMP_C m)

add_executable(demq-engine main.c cmd_integrate.c cmd_bench.c cmd_jam.c cmd_run.c ckpt.c
  cmd_analyze.c cmd_sweep.c joblock.c jobversion.c)
target_compile_options(demq-engine PRIVATE ${DEMQ_ENGINE_FLAGS})
target_compile_definitions(demq-engine PRIVATE
  DEMQ_BUILD_FLAGS="${DEMQ_ENGINE_FLAGS_STRING}")
target_include_directories(demq-engine PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine PRIVATE demq-engine-lib demq-contract PkgConfig::JANSSON ZLIB::ZLIB)
