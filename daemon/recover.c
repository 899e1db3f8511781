/* recover.c - what a previous daemon left running on this machine: its local workers. On
 * start, before serving, every job the database says is running with a local attempt is
 * reconciled (schema/queue.md, Recovery): a worker of a previous daemon that is still alive on
 * this host is stopped, not adopted (it is not our child: we could neither wait for its exit
 * status nor read its progress pipe); SIGTERM makes it checkpoint and exit 75, so stopping it
 * loses no work. Its attempt is closed as lost and the job requeued. Attempts in Slurm are not
 * touched here: they outlive daemons and the Slurm executor adopts them (slurm.c). */
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "demqd.h"

/* /proc/PID/NAME into buf (NUL-terminated); its length, or -1 if it cannot be read. */
static long read_proc(long long pid, const char *name, char *buf, size_t cap)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%lld/%s", pid, name);
    FILE *f = fopen(path, "re");
    if (!f)
        return -1;
    size_t n = fread(buf, 1, cap - 1, f);
    fclose(f);
    buf[n] = 0;
    return (long)n;
}

/* Alive and not a zombie, read from /proc/PID/stat. */
static int is_alive(long long pid)
{
    char buf[512];
    if (read_proc(pid, "stat", buf, sizeof buf) < 0)
        return 0;
    char *paren = strrchr(buf, ')');
    return paren && paren[1] == ' ' && paren[2] != 'Z' && paren[2] != 'X';
}

/* Is PID a worker of job KEY (its command line names the job directory)? Guards against a pid
 * reused by an unrelated process since the previous daemon died. */
static int is_our_worker(long long pid, const char *key)
{
    char buf[8192];
    const long r = read_proc(pid, "cmdline", buf, sizeof buf);
    if (r < 0)
        return 0;
    const size_t n = (size_t)r;
    int has_run = 0, has_key = 0;
    for (size_t i = 0; i < n; i += strlen(buf + i) + 1) {
        has_run |= !strcmp(buf + i, "run");
        size_t len = strlen(buf + i);
        has_key |= len > DEMQ_KEY_LEN && !strcmp(buf + i + len - DEMQ_KEY_LEN, key);
    }
    return has_run && has_key;
}

static int wait_gone(long long pid, double timeout_s)
{
    struct timespec ts = {0, 50 * 1000 * 1000};
    for (int i = 0; i < (int)(timeout_s / 0.05); i++) {
        if (!is_alive(pid))
            return 1;
        nanosleep(&ts, NULL);
    }
    return !is_alive(pid);
}

/* A worker of a previous daemon that is still running is stopped, not adopted: it is not our
 * child, so we could neither wait for its exit status nor read its progress pipe. SIGTERM makes
 * it checkpoint at its next step and exit 75, so stopping it loses no work; the job is then
 * requeued and resumes from that checkpoint under this daemon. Phase 0 signals, phase 1 waits
 * (SIGKILL after the grace period). Runs before the loop starts. */
static void stop_old(struct demqd *d, long long pid, const char *host, const char *key, int phase)
{
    if (strcmp(host, d->host)) {
        if (phase == 0)
            demqd_log(d, "recovery: job %s ran on host '%s', not here: not signalled", key, host);
        return;
    }
    if (!is_alive(pid) || !is_our_worker(pid, key))
        return;
    if (phase == 0) {
        demqd_log(d, "recovery: worker pid %lld of job %s is still running: SIGTERM", pid, key);
        kill((pid_t)pid, SIGTERM);
    } else if (!wait_gone(pid, d->cfg.grace_s)) {
        demqd_log(d, "recovery: pid %lld did not stop: SIGKILL", pid);
        kill((pid_t)pid, SIGKILL);
        wait_gone(pid, 5.0);
    }
}

int demqd_recover_local(struct demqd *d)
{
    int rc = demqd_db_recover(d, stop_old);
    if (rc > 0)
        demqd_log(d, "recovery: %d job(s) were running under a previous daemon: requeued", rc);
    return rc;
}
