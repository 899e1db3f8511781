# demq: the client. libcurl speaks HTTP on the daemon's Unix socket, jansson the JSON; no libuv.
pkg_check_modules(LIBCURL REQUIRED IMPORTED_TARGET libcurl)
add_executable(demq demq.c)
target_link_libraries(demq PRIVATE PkgConfig::LIBCURL PkgConfig::JANSSON m)
