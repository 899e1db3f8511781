# demq: the client. libcurl speaks HTTP on the daemon's Unix socket, jansson the JSON; no libuv.
# The job options are checked with the contract (libdemq-contract), as demqd checks them.
pkg_check_modules(LIBCURL REQUIRED IMPORTED_TARGET libcurl)
add_executable(demq main.c options.c where.c http.c select.c format.c proc.c jobs.c actions.c logs.c
  show.c rm.c watch.c export.c analyze.c daemon.c quickstart.c)
target_link_libraries(demq PRIVATE demq-contract PkgConfig::LIBCURL PkgConfig::JANSSON m)
target_compile_definitions(demq PRIVATE DEMQ_VERSION="${PROJECT_VERSION}")
