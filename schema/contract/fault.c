/* fault.c - the failure points of fault builds (fault.h): parses DEMQ_FAULT once, counts the
 * hits of each named point, and fails or crashes where it was asked to. Not compiled into
 * release builds. */
#include "fault.h"

#ifdef DEMQ_FAULTS
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_FAULTS 8

static struct fault {
    char name[48];
    int err;                         /* 0: crash */
    unsigned long from, count, hits; /* fails at hits from .. from + count - 1 (count 0: on) */
} faults[MAX_FAULTS];
static int n_faults = -1;

static int errno_of(const char *s)
{
    static const struct {
        const char *name;
        int err;
    } names[] = {{"ENOSPC", ENOSPC}, {"EIO", EIO},       {"ENOMEM", ENOMEM},
                 {"EACCES", EACCES}, {"EDQUOT", EDQUOT}, {"EMFILE", EMFILE}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strcmp(s, names[i].name))
            return names[i].err;
    return -1;
}

static void parse(void)
{
    n_faults = 0;
    const char *env = getenv("DEMQ_FAULT");
    char buf[512];
    if (!env || snprintf(buf, sizeof buf, "%s", env) >= (int)sizeof buf)
        return;
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t && n_faults < MAX_FAULTS;
         t = strtok_r(NULL, ",", &save)) {
        char *action = strchr(t, ':');
        if (!action)
            continue;
        *action++ = 0;
        char *nth = strchr(action, ':'), *count = NULL;
        if (nth) {
            *nth++ = 0;
            if ((count = strchr(nth, ':')))
                *count++ = 0;
        }
        struct fault *f = &faults[n_faults];
        f->err = strcmp(action, "crash") ? errno_of(action) : 0;
        f->from = nth ? strtoul(nth, NULL, 10) : 1;
        f->count = count ? strtoul(count, NULL, 10) : 0;
        if (f->err < 0 || f->from == 0 || snprintf(f->name, sizeof f->name, "%s", t) >= 48) {
            fprintf(stderr, "DEMQ_FAULT: cannot read '%s:%s'\n", t, action);
            continue;
        }
        n_faults++;
    }
}

int demq_fault_hit(const char *name)
{
    if (n_faults < 0)
        parse();
    for (int i = 0; i < n_faults; i++) {
        struct fault *f = &faults[i];
        if (strcmp(f->name, name) || ++f->hits < f->from ||
            (f->count && f->hits >= f->from + f->count))
            continue;
        if (!f->err) {
            fprintf(stderr, "DEMQ_FAULT: crash at '%s' (hit %lu)\n", name, f->hits);
            kill(getpid(), SIGKILL);
        }
        return f->err;
    }
    return 0;
}
#else
typedef int demq_fault_unused; /* ISO C forbids an empty translation unit */
#endif
