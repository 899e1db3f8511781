# libdemq-engine (physics, packings, file formats) and demq-engine, its command line.
add_library(demq-engine-lib STATIC
  error.c law.c rng.c system.c neigh.c contact.c integrate.c observe.c pack.c
  lammps_data.c file.c jam.c h5util.c packing.c shear.c traj.c voronoi.c
  d2min.c stats.c vanhove.c cluster.c trajread.c analyze.c
  sweep.c contact_avx512.c contact_avx2.c)
# The vector contact kernels are compiled for their instruction sets, AVX-512 (x86-64-v4: F,
# CD, DQ, BW, VL) and AVX2 (x86-64-v3), and chosen at run time from the CPU (contact.c);
# everything else stays x86-64 baseline. Their flags are fixed per file and come after the
# engine's, so a DEMQ_NATIVE build compiles them the same way; -mno-fma keeps every product and
# sum rounded apart (as -ffp-contract=off does), so their bits never depend on the build machine.
include(CheckCCompilerFlag)
check_c_compiler_flag("-march=x86-64-v4" DEMQ_CC_AVX512)
if(DEMQ_CC_AVX512)
  set_source_files_properties(contact_avx512.c PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v4;-mtune=generic;-mno-fma;-ffp-contract=off"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX512)
endif()
check_c_compiler_flag("-march=x86-64-v3" DEMQ_CC_AVX2)
if(DEMQ_CC_AVX2)
  set_source_files_properties(contact_avx2.c PROPERTIES
    COMPILE_OPTIONS "-march=x86-64-v3;-mtune=generic;-mno-fma;-ffp-contract=off"
    COMPILE_DEFINITIONS DEMQ_HAVE_AVX2)
endif()
set_target_properties(demq-engine-lib PROPERTIES OUTPUT_NAME demq-engine)
target_include_directories(demq-engine-lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(demq-engine-lib PRIVATE ${DEMQ_ENGINE_FLAGS})
target_include_directories(demq-engine-lib PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine-lib PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine-lib PUBLIC ${HDF5_C_LIBRARIES} OpenMP::OpenMP_C m)

add_executable(demq-engine main.c cmd_integrate.c cmd_bench.c cmd_jam.c cmd_run.c ckpt.c
  cmd_analyze.c cmd_sweep.c)
target_compile_options(demq-engine PRIVATE ${DEMQ_ENGINE_FLAGS})
target_compile_definitions(demq-engine PRIVATE
  DEMQ_BUILD_FLAGS="${DEMQ_ENGINE_FLAGS_STRING}")
target_include_directories(demq-engine PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(demq-engine PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(demq-engine PRIVATE demq-engine-lib PkgConfig::JANSSON ZLIB::ZLIB)
