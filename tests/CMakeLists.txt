# The test programs: unit/ (one program per module, label unit) and integration/ (processes,
# files, LAMMPS; label integration). Each program prints "N passed, N failed" last.
set(DEMQ_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "The shared/ folder beside the repository (LAMMPS kit, paper, docs)")

function(demq_unit_test name)
  add_executable(${name} unit/${name}.c)
  target_include_directories(${name} PRIVATE unit)
  target_link_libraries(${name} PRIVATE demq-engine-lib)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS unit)
endfunction()

demq_unit_test(test_law)
demq_unit_test(test_neigh)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
endif()
