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
demq_unit_test(test_ledger)
demq_unit_test(test_lammps_data)
demq_unit_test(test_jam)
demq_unit_test(test_driven)
demq_unit_test(test_shear)
demq_unit_test(test_voronoi)
demq_unit_test(test_d2min)
demq_unit_test(test_stats)
demq_unit_test(test_kernel)
set_tests_properties(test_kernel PROPERTIES SKIP_RETURN_CODE 77)
demq_unit_test(test_vanhove)
demq_unit_test(test_cluster)
demq_unit_test(test_sweep)
demq_unit_test(test_threads)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
endif()

find_program(PYTHON3 python3 REQUIRED)
add_test(NAME cli_engine
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_engine.sh $<TARGET_FILE:demq-engine>)
foreach(mu 0.1 1)
  add_test(NAME lammps_crosscheck_mu${mu}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/lammps_crosscheck.sh
                   $<TARGET_FILE:demq-engine> ${DEMQ_SHARED_DIR} ${mu})
endforeach()
add_test(NAME shear_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/shear_run.sh $<TARGET_FILE:demq-engine>)
add_test(NAME restart
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/restart.sh $<TARGET_FILE:demq-engine>
                 ${DEMQ_SHARED_DIR})
add_test(NAME analyze_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/analyze_run.sh $<TARGET_FILE:demq-engine>)
set_tests_properties(cli_engine lammps_crosscheck_mu0.1 lammps_crosscheck_mu1 shear_run restart
                     analyze_run PROPERTIES LABELS integration)

# J4 jams the eight friction values of the paper: minutes, so release build only (label slow)
add_executable(test_jam_mu unit/test_jam_mu.c)
target_include_directories(test_jam_mu PRIVATE unit)
target_link_libraries(test_jam_mu PRIVATE demq-engine-lib)
add_test(NAME test_jam_mu COMMAND test_jam_mu)
set_tests_properties(test_jam_mu PROPERTIES LABELS slow)

# The contract of the three programs (schema/contract/): unit test. demqd: integration tests
# with real daemons, workers and kills.
# The daemon tests share one jammed packing (fixture daemon_packing, about 10 s once).
add_executable(test_contract unit/test_contract.c)
target_include_directories(test_contract PRIVATE unit)
target_link_libraries(test_contract PRIVATE demq-contract)
add_test(NAME test_contract COMMAND test_contract)
set_tests_properties(test_contract PROPERTIES LABELS unit)

set(DEMQD_PACKING ${CMAKE_CURRENT_BINARY_DIR}/daemon-p256.h5)
add_test(NAME daemon_packing
         COMMAND $<TARGET_FILE:demq-engine> jam --mu 0.1 --seed 1 --n 256 --output ${DEMQD_PACKING})
set_tests_properties(daemon_packing PROPERTIES FIXTURES_SETUP daemon_packing LABELS integration)
foreach(t daemon_cli daemon_clients daemon_sweep daemon_kill_worker daemon_recovery)
  add_test(NAME ${t}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${t}.sh $<TARGET_FILE:demqd>
                   $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
  set_tests_properties(${t} PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                       TIMEOUT 300)
endforeach()
# these run two workers each: under ctest -j they take both cores
set_tests_properties(daemon_sweep daemon_kill_worker daemon_recovery PROPERTIES PROCESSORS 2)

# demq, the client, through a real daemon and real workers
add_test(NAME client
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client.sh $<TARGET_FILE:demq>
                 $<TARGET_FILE:demqd> $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
set_tests_properties(client PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                     TIMEOUT 300 PROCESSORS 2)
# where demq finds the daemon: options, environment, config file, per-user default
add_test(NAME client_where
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client_where.sh $<TARGET_FILE:demq>
                 $<TARGET_FILE:demqd>)
set_tests_properties(client_where PROPERTIES LABELS integration TIMEOUT 120)
# cmake --install into a prefix: the programs, scripts, man pages and completions users get
add_test(NAME client_install
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client_install.sh ${CMAKE_BINARY_DIR})
set_tests_properties(client_install PROPERTIES LABELS integration TIMEOUT 120)
# the README's command lines as written: the demq tour, the daemon stop of "Two commands"
add_test(NAME client_readme
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client_readme.sh
                 ${PROJECT_SOURCE_DIR}/README.md ${CMAKE_BINARY_DIR})
set_tests_properties(client_readme PROPERTIES LABELS integration TIMEOUT 900 PROCESSORS 2)
