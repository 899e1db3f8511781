# demq: the client. libcurl speaks HTTP on the daemon's Unix socket, jansson the JSON; no libuv.
# The job options are checked with the contract (libdemq-contract), as demqd checks them.
pkg_check_modules(LIBCURL REQUIRED IMPORTED_TARGET libcurl)
add_executable(demq main.c options.c where.c http.c select.c format.c proc.c jobs.c sweepfile.c
  dryrun.c actions.c logs.c show.c rm.c watch.c export.c analyze.c daemon.c quickstart.c
  completion.c)
target_link_libraries(demq PRIVATE demq-contract PkgConfig::LIBCURL PkgConfig::JANSSON m)
target_compile_definitions(demq PRIVATE DEMQ_VERSION="${PROJECT_VERSION}")

# What users run, installed by 'cmake --install': the three programs, the plotting scripts demq
# runs (as demq-plot-phi and demq-plot-analysis beside it, where it looks for them), the shell
# completions (made by 'demq --completion' from its command table) and the man pages (made by
# mkman.sh from the programs' own --help).
include(GNUInstallDirs)
set(DEMQ_DOC ${CMAKE_CURRENT_BINARY_DIR})
add_custom_command(OUTPUT ${DEMQ_DOC}/demq.bash ${DEMQ_DOC}/_demq
  COMMAND sh -c "'$<TARGET_FILE:demq>' --completion bash > demq.bash"
  COMMAND sh -c "'$<TARGET_FILE:demq>' --completion zsh > _demq"
  WORKING_DIRECTORY ${DEMQ_DOC} DEPENDS demq VERBATIM)
set(DEMQ_MKMAN sh ${CMAKE_CURRENT_SOURCE_DIR}/mkman.sh)
add_custom_command(OUTPUT ${DEMQ_DOC}/demq.1
  COMMAND ${DEMQ_MKMAN} ${DEMQ_DOC}/demq.1 1 demq "the client of the demq job daemon"
          ${PROJECT_VERSION} $<TARGET_FILE:demq> --commands
  DEPENDS demq mkman.sh VERBATIM)
add_custom_command(OUTPUT ${DEMQ_DOC}/demqd.8
  COMMAND ${DEMQ_MKMAN} ${DEMQ_DOC}/demqd.8 8 demqd "the demq job daemon" ${PROJECT_VERSION}
          $<TARGET_FILE:demqd>
  DEPENDS demqd mkman.sh VERBATIM)
add_custom_command(OUTPUT ${DEMQ_DOC}/demq-engine.1
  COMMAND ${DEMQ_MKMAN} ${DEMQ_DOC}/demq-engine.1 1 demq-engine
          "the DEM engine of demq: packings, cyclic-shear jobs, analysis" ${PROJECT_VERSION}
          $<TARGET_FILE:demq-engine> --commands
  DEPENDS demq-engine mkman.sh VERBATIM)
add_custom_target(demq-docs ALL DEPENDS ${DEMQ_DOC}/demq.bash ${DEMQ_DOC}/_demq ${DEMQ_DOC}/demq.1
  ${DEMQ_DOC}/demqd.8 ${DEMQ_DOC}/demq-engine.1)

install(TARGETS demq demqd demq-engine RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot-phi DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME demq-plot-phi)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot-analysis DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME demq-plot-analysis)
install(FILES ${DEMQ_DOC}/demq.bash RENAME demq
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
install(FILES ${DEMQ_DOC}/_demq DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/site-functions)
install(FILES ${DEMQ_DOC}/demq.1 ${DEMQ_DOC}/demq-engine.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${DEMQ_DOC}/demqd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
