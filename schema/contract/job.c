/* job.c - the rest of what the engine and the daemon say to each other through a job
 * directory: exit codes and their outcomes, the progress record, file names. */
#include "contract.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

enum demq_outcome demq_exit_outcome(int exit_status, int term_signal)
{
    if (term_signal)
        return DEMQ_OUTCOME_CRASHED;
    switch (exit_status) {
    case DEMQ_EXIT_OK:
        return DEMQ_OUTCOME_SUCCEEDED;
    case DEMQ_EXIT_CHECKPOINTED:
        return DEMQ_OUTCOME_CHECKPOINTED;
    case DEMQ_EXIT_USAGE:
    case DEMQ_EXIT_DATAERR:
        return DEMQ_OUTCOME_REFUSED;
    case DEMQ_EXIT_LOCKED:
        return DEMQ_OUTCOME_LOCKED;
    default:
        return DEMQ_OUTCOME_CRASHED;
    }
}

const char *demq_exit_reason(int exit_status)
{
    switch (exit_status) {
    case DEMQ_EXIT_OK:
        return "finished";
    case DEMQ_EXIT_INTERNAL:
        return "internal or I/O error";
    case DEMQ_EXIT_USAGE:
        return "usage";
    case DEMQ_EXIT_DATAERR:
        return "bad parameters";
    case DEMQ_EXIT_NOINPUT:
        return "missing input";
    case DEMQ_EXIT_LOCKED:
        return "job directory in use by another engine";
    case DEMQ_EXIT_SOFTWARE:
        return "internal error";
    case DEMQ_EXIT_CANTCREAT:
        return "output not written";
    case DEMQ_EXIT_CHECKPOINTED:
        return "checkpointed";
    default:
        return "unexpected exit status";
    }
}

json_t *demq_progress_json(const struct demq_progress *p, int has_shear)
{
    json_t *o = has_shear
                    ? json_pack("{s:I, s:I, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:f}", "cycle",
                                (json_int_t)p->cycle, "cycles", (json_int_t)p->cycles, "step",
                                (json_int_t)p->step, "steps_total", (json_int_t)p->steps_total,
                                "gamma", p->gamma, "phi", p->phi, "pressure", p->pressure, "H",
                                p->H, "steps_per_s", p->steps_per_s, "eta_s", p->eta_s)
                    : json_object();
    if (o && (json_object_set_new(o, "state", json_string(p->state)) ||
              json_object_set_new(o, "unix_time", json_real(p->unix_time)))) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *demq_progress_jam_json(const struct demq_progress_jam *p)
{
    return json_pack("{s:s, s:f, s:f, s:f, s:f, s:I, s:f, s:f, s:f}", "state",
                     DEMQ_PROGRESS_JAMMING, "phi", p->phi, "pressure", p->pressure,
                     "target_pressure", p->target_pressure, "fraction", p->fraction, "jam_step",
                     (json_int_t)p->jam_step, "steps_per_s", p->steps_per_s, "eta_s", p->eta_s,
                     "unix_time", p->unix_time);
}

int demq_checkpoint_name(char *out, size_t size, uint64_t step)
{
    int len = snprintf(out, size, "ckpt-%012llu.h5", (unsigned long long)step);
    return len < 0 || (size_t)len >= size ? -ENAMETOOLONG : 0;
}

int demq_checkpoint_step(const char *name, uint64_t *step)
{
    size_t len = strlen(name);
    if (strncmp(name, "ckpt-", 5) || len < 5 + 12 + 3 || strcmp(name + len - 3, ".h5"))
        return 0;
    uint64_t v = 0;
    for (const char *c = name + 5; c < name + len - 3; c++) {
        if (*c < '0' || *c > '9' || v > (UINT64_MAX - 9) / 10)
            return 0;
        v = 10 * v + (uint64_t)(*c - '0');
    }
    *step = v;
    return 1;
}

int demq_ckpt_userblock_jam_step(const char *block, size_t n, uint64_t *jam_step)
{
    char ub[DEMQ_CKPT_USERBLOCK + 1];
    if (n > DEMQ_CKPT_USERBLOCK)
        n = DEMQ_CKPT_USERBLOCK;
    memcpy(ub, block, n);
    ub[n] = 0;
    if (strncmp(ub, DEMQ_CKPT_MAGIC, strlen(DEMQ_CKPT_MAGIC)))
        return 0;
    const char *line = strstr(ub, "\n" DEMQ_CKPT_JAM_STEP " ");
    if (!line)
        return 0;
    line += strlen("\n" DEMQ_CKPT_JAM_STEP " ");
    uint64_t v = 0;
    const char *c = line;
    for (; *c >= '0' && *c <= '9'; c++) {
        if (v > (UINT64_MAX - 9) / 10)
            return 0;
        v = 10 * v + (uint64_t)(*c - '0');
    }
    if (c == line || *c != '\n')
        return 0;
    *jam_step = v;
    return 1;
}

int demq_attempt_log_name(char *out, size_t size, long long attempt)
{
    int len = snprintf(out, size, "%s/%lld.log", DEMQ_JOB_ATTEMPTS, attempt);
    return len < 0 || (size_t)len >= size ? -ENAMETOOLONG : 0;
}

int demq_path_join(char *out, size_t size, const char *dir, const char *name)
{
    int len = snprintf(out, size, "%s/%s", dir, name);
    if (len < 0 || (size_t)len >= size) {
        if (size)
            out[0] = 0;
        return -ENAMETOOLONG;
    }
    return 0;
}
