# The test programs: unit/ (one program per module, label unit) and integration/ (processes,
# files, LAMMPS; label integration). Each program prints "N passed, N failed" last.
# Everything they read is here (data/) or made by a fixture.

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
target_compile_definitions(test_shear PRIVATE DEMQ_SHEAR_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data/shear")
demq_unit_test(test_voronoi)
demq_unit_test(test_d2min)
demq_unit_test(test_stats)
demq_unit_test(test_kernel)
set_tests_properties(test_kernel PROPERTIES SKIP_RETURN_CODE 77)
demq_unit_test(test_vanhove)
demq_unit_test(test_cluster)
demq_unit_test(test_sweep)
demq_unit_test(test_threads)
demq_unit_test(test_job)
demq_unit_test(test_ckpt)
target_link_libraries(test_ckpt PRIVATE ZLIB::ZLIB) # reseals the checkpoints it alters
demq_unit_test(test_traj)
demq_unit_test(test_h5)
# minutes each (test_jam 286 s, test_threads 102 s under ASan): also slow, which the sanitizer
# build of scripts/test leaves out; the release build runs every test
set_tests_properties(test_jam test_threads PROPERTIES LABELS "unit;slow")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/unit/contact_tests.cmake)
endif()

find_program(PYTHON3 python3 REQUIRED)
add_test(NAME cli_engine
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_engine.sh $<TARGET_FILE:demq-engine>)
# The LAMMPS cross-check on two packings of the project's own, at four friction values:
# data/lammps/jam5000.data (carried: `jam --mu 0.1 --seed 1 --n 5000`, minutes to make, see
# data/lammps/README.md) and a 1000-disk one jammed at mu = 0.5 from seed 2 (fixture
# lammps_packing, about 30 s once).
set(DEMQ_PACKING_jam5000 ${CMAKE_CURRENT_SOURCE_DIR}/data/lammps/jam5000.data)
set(DEMQ_PACKING_jam1000 ${CMAKE_CURRENT_BINARY_DIR}/jam1000-mu0.5-s2.data)
add_test(NAME lammps_packing
         COMMAND $<TARGET_FILE:demq-engine> jam --mu 0.5 --seed 2 --n 1000
                 --output ${CMAKE_CURRENT_BINARY_DIR}/jam1000-mu0.5-s2.h5
                 --write-data ${DEMQ_PACKING_jam1000})
set_tests_properties(lammps_packing PROPERTIES FIXTURES_SETUP lammps_packing LABELS integration)
set(DEMQ_CROSSCHECKS)
foreach(mu 0.02 0.1 0.5 1)
  foreach(p jam5000 jam1000)
    add_test(NAME lammps_crosscheck_${p}_mu${mu}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/lammps_crosscheck.sh
                     $<TARGET_FILE:demq-engine> ${DEMQ_PACKING_${p}} ${mu})
    list(APPEND DEMQ_CROSSCHECKS lammps_crosscheck_${p}_mu${mu})
  endforeach()
  set_tests_properties(lammps_crosscheck_jam1000_mu${mu}
                       PROPERTIES FIXTURES_REQUIRED lammps_packing)
endforeach()
add_test(NAME shear_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/shear_run.sh $<TARGET_FILE:demq-engine>)
add_test(NAME restart
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/restart.sh $<TARGET_FILE:demq-engine>
                 ${DEMQ_PACKING_jam5000})
add_test(NAME jam_restart
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/jam_restart.sh
                 $<TARGET_FILE:demq-engine>)
add_test(NAME analyze_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/analyze_run.sh $<TARGET_FILE:demq-engine>)
set_tests_properties(cli_engine ${DEMQ_CROSSCHECKS} shear_run restart jam_restart analyze_run
                     PROPERTIES LABELS integration)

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
# exit 75 with nothing saved is "stopped", not "checkpointed" (issue 16 item 13)
add_test(NAME daemon_stopped
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/daemon_stopped.sh $<TARGET_FILE:demqd>
                 $<TARGET_FILE:demq-engine> ${DEMQD_PACKING} $<TARGET_FILE:demq>)
set_tests_properties(daemon_stopped PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                     TIMEOUT 300)
foreach(t daemon_cli daemon_clients daemon_sweep daemon_kill_worker daemon_recovery daemon_trust)
  add_test(NAME ${t}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${t}.sh $<TARGET_FILE:demqd>
                   $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
  set_tests_properties(${t} PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                       TIMEOUT 300)
endforeach()
# demqd through its failure points: only in a build that has them (DEMQ_FAULTS, the sanitizer
# build of scripts/test)
if(DEMQ_FAULTS)
  add_test(NAME daemon_faults
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/daemon_faults.sh $<TARGET_FILE:demqd>
                   $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
  set_tests_properties(daemon_faults PROPERTIES LABELS fault FIXTURES_REQUIRED daemon_packing
                       TIMEOUT 600)
  # the engine's checkpoint and trajectory writes through theirs (ckpt.*, traj.*)
  add_test(NAME engine_faults
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/engine_faults.sh
                   $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
  set_tests_properties(engine_faults PROPERTIES LABELS fault FIXTURES_REQUIRED daemon_packing
                       TIMEOUT 900)
endif()
# these run two workers each: under ctest -j they take both cores
set_tests_properties(daemon_sweep daemon_kill_worker daemon_recovery PROPERTIES PROCESSORS 2)

# demq-engine run's guards of a job directory: the lock (one engine at a time), the version
# rule, and the same bits when a resume changes the contact kernel
add_test(NAME engine_guard
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/engine_guard.sh
                 $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
set_tests_properties(engine_guard PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                     TIMEOUT 300)

# demq, the client, through a real daemon and real workers
add_test(NAME client
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client.sh $<TARGET_FILE:demq>
                 $<TARGET_FILE:demqd> $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
set_tests_properties(client PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                     TIMEOUT 300 PROCESSORS 2)
# demq sweep --file and --dry-run: the campaigns' costs, bad files, a file's sweep = the options'
add_test(NAME client_sweepfile
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/client_sweepfile.sh $<TARGET_FILE:demq>
                 $<TARGET_FILE:demqd> $<TARGET_FILE:demq-engine> ${PROJECT_SOURCE_DIR}/campaigns)
set_tests_properties(client_sweepfile PROPERTIES LABELS integration TIMEOUT 300 PROCESSORS 2)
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

# the Python reader (python/demq) through a real daemon and workers, with Debian's python3
add_test(NAME python_reader
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/python_reader.sh $<TARGET_FILE:demq>
                 $<TARGET_FILE:demqd> $<TARGET_FILE:demq-engine> ${DEMQD_PACKING})
set_tests_properties(python_reader PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                     TIMEOUT 300 PROCESSORS 2)

# scripts/slurm-local and the batch wrapper scripts/demq-slurm-job against a real one-node
# Slurm cluster (its own /tmp directory and port; needs root and install-deps' slurm-wlm)
add_test(NAME slurm_local
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/slurm_local.sh ${PROJECT_SOURCE_DIR}/scripts)
set_tests_properties(slurm_local PROPERTIES LABELS integration TIMEOUT 600 PROCESSORS 2)

# demqd --executor slurm against a real one-node cluster each (scripts/slurm-local in its own
# /tmp directory and port, stopped in the test's trap; root and install-deps' slurm-wlm): the
# issue 15 "Done when" items, small fast jobs on the daemon tests' packing
foreach(t slurm_sweep slurm_requeue slurm_restart slurm_scale slurm_timelimit)
  add_test(NAME ${t}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${t}.sh $<TARGET_FILE:demqd>
                   $<TARGET_FILE:demq-engine> ${DEMQD_PACKING} ${PROJECT_SOURCE_DIR}/scripts)
  set_tests_properties(${t} PROPERTIES LABELS integration FIXTURES_REQUIRED daemon_packing
                       TIMEOUT 1800 PROCESSORS 2)
endforeach()
# minutes of 1-minute Slurm jobs
set_tests_properties(slurm_timelimit PROPERTIES LABELS "integration;slow")

# libFuzzer targets (a clang build with DEMQ_FUZZ; scripts/fuzz runs them against their seed
# corpora in tests/fuzz/corpus/)
if(DEMQ_FUZZ)
  add_executable(fuzz_http fuzz/fuzz_http.c)
  target_link_libraries(fuzz_http PRIVATE demqd-lib)
  target_link_options(fuzz_http PRIVATE -fsanitize=fuzzer)
  # the configuration readers: LAMMPS data and packing (HDF5) files, raw bytes, and packings
  # written by HDF5 with hostile contents (fuzz_packing_fields)
  foreach(t fuzz_lammps fuzz_packing fuzz_packing_fields)
    add_executable(${t} fuzz/${t}.c)
    target_include_directories(${t} PRIVATE fuzz)
    target_link_libraries(${t} PRIVATE demq-engine-lib)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# The house habits, checked on this build (scripts/lint: clang-format 14, clang-tidy's function
# size and bug-prone checks, the exported-name prefixes, no call cycle between files or layers,
# cppcheck), and the fuzzers: the HTTP server, the LAMMPS reader and the packing reader on
# valid HDF5 files of hostile contents (fuzz_packing_fields) for 30 s each, then every seed
# input of all four replayed (in a clang build of their own, build-fuzz; the packing reader
# fed raw bytes, fuzz_packing, is only replayed: its longer runs find HDF5's own bugs,
# tests/fuzz/known/).
if(NOT DEMQ_SANITIZE AND NOT DEMQ_FUZZ)
  add_test(NAME lint COMMAND python3 ${PROJECT_SOURCE_DIR}/scripts/lint --build ${CMAKE_BINARY_DIR})
  set_tests_properties(lint PROPERTIES LABELS lint TIMEOUT 1200 PROCESSORS 2)
  add_test(NAME fuzz
           COMMAND bash -c "scripts/fuzz --seconds 30 fuzz_http fuzz_lammps fuzz_packing_fields && scripts/fuzz --replay"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(fuzz PROPERTIES LABELS fuzz TIMEOUT 1200 PROCESSORS 2)
endif()
