# The contact-level verification programs (VERIFICATION.md rows C1-C11, C14), included from
# tests/CMakeLists.txt. Paths are relative to this file, whoever includes it.
foreach(name test_collision test_oblique test_rolling)
  add_executable(${name} ${CMAKE_CURRENT_LIST_DIR}/${name}.c)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_LIST_DIR})
  target_link_libraries(${name} PRIVATE demq-engine-lib)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS unit)
endforeach()
