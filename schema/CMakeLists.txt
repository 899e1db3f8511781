# libdemq-contract: what demq-engine, demqd and demq share about a job (contract/contract.h):
# parameters, cycle lists, exit codes, the progress record, job-directory names. jansson only.
add_library(demq-contract STATIC contract/params.c contract/cycles.c contract/number.c
  contract/job.c contract/fault.c)
target_include_directories(demq-contract PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/contract)
target_link_libraries(demq-contract PUBLIC PkgConfig::JANSSON m)
