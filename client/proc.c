/* proc.c - the client's dealings with other programs: where this executable and the scripts of
 * scripts/ are, running a program and waiting for it. No HTTP here. */
#include "demq.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

void demq_sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

void *demq_xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) {
        fprintf(stderr, "demq: out of memory\n");
        exit(71);
    }
    return p;
}

int demq_self_dir(char *out, size_t cap)
{
    char self[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0)
        return -1;
    self[n] = 0;
    char *slash = strrchr(self, '/');
    if (!slash)
        return -1;
    *slash = 0;
    return snprintf(out, cap, "%s", self) < (int)cap ? 0 : -1;
}

void demq_find_script(const char *name, const char *env_name, char *script, size_t cap)
{
    const char *env = getenv(env_name);
    char self[PATH_MAX];
    script[0] = '\0';
    if (env && *env) {
        snprintf(script, cap, "%s", env);
    } else if (!demq_self_dir(self, sizeof self)) {
        snprintf(script, cap, "%.3000s/demq-%s", self, name);
        if (access(script, R_OK) != 0)
            snprintf(script, cap, "%.3000s/../../scripts/%s", self, name);
    }
    if (access(script, R_OK) != 0)
        script[0] = '\0';
}

int demq_run_wait(char *const argv[], int is_quiet)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0)
        return 127;
    if (pid == 0) {
        if (is_quiet) {
            int fd = open("/dev/null", O_WRONLY);
            if (fd >= 0)
                dup2(fd, 1);
        }
        execv(argv[0], argv);
        fprintf(stderr, "demq: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    int status = 0;
    if (waitpid(pid, &status, 0) < 0)
        return 127;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int demq_mkdir_p(const char *dir, mode_t mode)
{
    char p[PATH_MAX];
    if (snprintf(p, sizeof p, "%s", dir) >= (int)sizeof p) {
        errno = ENAMETOOLONG;
        return -1;
    }
    for (char *s = p + 1; *s; s++) {
        if (*s != '/')
            continue;
        *s = 0;
        if (mkdir(p, mode) && errno != EEXIST)
            return -1;
        *s = '/';
    }
    return mkdir(p, mode) && errno != EEXIST ? -1 : 0;
}
