# demq: a DEM engine, a job daemon and a client for sweeps of frictional-disk shear simulations.
cmake_minimum_required(VERSION 3.25)
project(demq VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DEMQ_WERROR "Treat warnings as errors (CI)" OFF)
option(DEMQ_NATIVE "Compile the engine with -march=native (binaries then stay on this CPU)" OFF)
option(DEMQ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DEMQ_FAULTS "Compile the failure points (schema/contract/fault.h) for the fault tests" OFF)
option(DEMQ_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; scripts/fuzz)" OFF)

add_compile_definitions(_POSIX_C_SOURCE=200809L)
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes
                    -Wmissing-prototypes -Wformat=2)
if(DEMQ_WERROR)
  add_compile_options(-Werror)
endif()
if(DEMQ_FAULTS)
  add_compile_definitions(DEMQ_FAULTS)
endif()
if(DEMQ_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DEMQ_FUZZ needs clang (CC=clang): libFuzzer is clang's")
  endif()
  # coverage for everything; the targets themselves link -fsanitize=fuzzer (tests/fuzz)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DEMQ_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Determinism: the engine never uses -ffast-math, and forbids FMA contraction so that every
# build on every machine rounds the same way.
set(DEMQ_ENGINE_FLAGS -O3 -ffp-contract=off)
if(DEMQ_NATIVE)
  list(APPEND DEMQ_ENGINE_FLAGS -march=native)
endif()
string(JOIN " " DEMQ_ENGINE_FLAGS_STRING ${CMAKE_C_COMPILER_ID} ${CMAKE_C_COMPILER_VERSION}
       ${DEMQ_ENGINE_FLAGS})
if(DEMQ_SANITIZE)
  string(APPEND DEMQ_ENGINE_FLAGS_STRING " asan+ubsan")
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED) # crc32 of checkpoints
find_package(OpenMP REQUIRED COMPONENTS C) # the engine's threads (GCC's libgomp)

add_subdirectory(schema)
add_subdirectory(engine)
add_subdirectory(daemon)
add_subdirectory(client)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
