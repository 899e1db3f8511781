/* fuzz_http.c - libFuzzer target: whatever a client sends, into demqd's HTTP server and API
 * (http.c, api.c, sweep.c, db.c on a real SQLite file) over a real Unix socket and libuv loop.
 * Each input is one connection: written, the write side shut, the answer read to its end. A
 * crash, a leak (ASan/LSan), a hang (no answer within 5 s: abort) or an answer that is not
 * HTTP is a finding. The daemon runs no workers (--workers 0), so no process is started. */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "demqd.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct demqd d;

static void on_drained(struct demqd *dq)
{
    (void)dq;
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static char dir[] = "/tmp/dqfuzz.XXXXXX", sock[128];
    if (!mkdtemp(dir) || chdir(dir))
        abort();
    snprintf(sock, sizeof sock, "%s/s.sock", dir);
    signal(SIGPIPE, SIG_IGN);
    d.log.fd = -1;
    d.on_drained = on_drained;
    d.cfg = (struct demqd_config){.state_dir = dir,
                                  .socket_path = sock,
                                  .engine = "/bin/false",
                                  .self_exe = "/bin/false",
                                  .workers = 0,
                                  .max_attempts = 5,
                                  .backoff_s = 10,
                                  .grace_s = 1,
                                  .body_limit_bytes = 1 << 16,
                                  .progress_interval_s = 2,
                                  .checkpoint_min_wall_s = -1,
                                  .idle_timeout_s = 5,
                                  .request_timeout_s = 5};
    snprintf(d.engine_version, sizeof d.engine_version, "0.0.0-fuzz");
    snprintf(d.jobs_dir, sizeof d.jobs_dir, "%s/jobs", dir);
    d.ex = &demqd_local_executor; /* with --workers 0: it starts nothing */
    snprintf(d.host, sizeof d.host, "fuzz");
    d.loop = uv_default_loop();
    if (demqd_db_open(&d, "demq.db") || demqd_http_start(&d)) {
        fprintf(stderr, "fuzz_http: %s\n", d.errmsg);
        abort();
    }
    /* durability costs an fsync per request; the fuzzer wants speed, not a disk test */
    sqlite3_exec(d.db, "PRAGMA synchronous = OFF", NULL, NULL, NULL);
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK, 0);
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    snprintf(a.sun_path, sizeof a.sun_path, "%s", d.cfg.socket_path);
    if (fd < 0 || connect(fd, (struct sockaddr *)&a, sizeof a))
        abort();
    size_t off = 0, n_answer = 0;
    char answer[16];
    int is_shut = 0;
    const double t_end = now_s() + 5.0;
    for (;;) {
        if (off < size) {
            ssize_t w = write(fd, data + off, size - off);
            if (w > 0)
                off += (size_t)w;
            else if (w < 0 && errno != EAGAIN)
                off = size; /* the daemon closed: it may answer before reading everything */
        } else if (!is_shut) {
            shutdown(fd, SHUT_WR);
            is_shut = 1;
        }
        uv_run(d.loop, UV_RUN_NOWAIT);
        char buf[4096];
        ssize_t r = read(fd, buf, sizeof buf);
        if (r > 0) {
            size_t k = (size_t)r < sizeof answer - n_answer ? (size_t)r : sizeof answer - n_answer;
            memcpy(answer + n_answer, buf, k);
            n_answer += k;
        } else if (r == 0 || (r < 0 && errno != EAGAIN)) {
            break;
        }
        if (now_s() > t_end) {
            fprintf(stderr, "fuzz_http: no end of the answer within 5 s\n");
            abort();
        }
    }
    close(fd);
    for (int i = 0; i < 4; i++) /* let the daemon close its side */
        uv_run(d.loop, UV_RUN_NOWAIT);
    if (n_answer && (n_answer < 9 || memcmp(answer, "HTTP/1.1 ", 9))) {
        fprintf(stderr, "fuzz_http: an answer that is not HTTP/1.1\n");
        abort();
    }
    return 0;
}
