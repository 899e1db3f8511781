/* show.c - demq show: one job, its parameters (with the number of cycles it runs), progress,
 * every attempt with the point it resumed from and, when it failed, the engine's error line
 * from its log (the state directory's, when it is on this machine), and its directory. */
#include "demq.h"

#include <math.h>
#include <string.h>

/* "20", or "150 (from strain 600)": the cycles a job runs, as the contract counts them */
static void cycles_text(json_t *j, char *out, size_t cap)
{
    if (json_is_integer(json_object_get(j, "cycles"))) {
        snprintf(out, cap, "%lld", demq_int(j, "cycles"));
        return;
    }
    struct demq_job_params p;
    demq_job_params_init(&p);
    p.gamma = demq_num(j, "gamma");
    if (json_is_number(json_object_get(j, "strain")))
        p.strain = demq_num(j, "strain");
    int is_capped;
    unsigned long long c = demq_job_params_cycles(&p, &is_capped);
    snprintf(out, cap, "%llu (from strain %g%s)", c, p.strain, is_capped ? ", capped" : "");
}

static void show_params(json_t *j)
{
    char cycles[96];
    cycles_text(j, cycles, sizeof cycles);
    printf("job %lld  key %s  state %s\n", demq_int(j, "id"), demq_str(j, "key"),
           demq_shown_state(j));
    printf("  mu ");
    demq_fprint_real(stdout, demq_num(j, "mu"));
    printf("  Gamma ");
    demq_fprint_real(stdout, demq_num(j, "gamma"));
    printf("  seed %lld  N %lld\n", demq_int(j, "seed"), demq_int(j, "n"));
    printf("  pressure %g  I %g  cycles %s  packing %s\n", demq_num(j, "pressure"),
           demq_num(j, "inertial_number"), cycles,
           json_is_string(json_object_get(j, "packing")) ? demq_str(j, "packing") : "(jammed)");
    if (json_is_string(json_object_get(j, "hires_cycles")))
        printf("  high-resolution cycles %s\n", demq_str(j, "hires_cycles"));
    const char *ex = json_string_value(json_object_get(j, "executor"));
    printf("  priority %lld  attempts %lld  failures %lld  engine %s%s%s\n",
           demq_int(j, "priority"), demq_int(j, "attempts"), demq_int(j, "failures"),
           demq_str(j, "engine_version"), ex ? "  executor " : "", ex ? ex : "");
    if (json_is_string(json_object_get(j, "last_error")))
        printf("  last error: %s\n", demq_str(j, "last_error"));
    json_t *sw = json_object_get(j, "sweeps");
    if (json_array_size(sw)) {
        printf("  sweeps:");
        size_t i;
        json_t *s;
        json_array_foreach(sw, i, s) printf(" %s", json_string_value(s));
        printf("\n");
    }
}

static void show_progress(json_t *j)
{
    json_t *p = json_object_get(j, "progress");
    if (!json_is_object(p))
        return;
    if (!strcmp(demq_str(p, "state"), DEMQ_PROGRESS_STARTING)) {
        printf("  progress: starting (jamming the packing or loading it)\n");
        return;
    }
    char eta[32];
    if (!strcmp(demq_str(p, "state"), DEMQ_PROGRESS_JAMMING)) {
        demq_fmt_eta(eta, sizeof eta, demq_num(p, "eta_s"));
        printf("  progress: jamming the packing, phi %.5f, pressure %.4g (target %.4g), about "
               "%.0f%% done, %.0f steps/s, ETA %s\n",
               demq_num(p, "phi"), demq_num(p, "pressure"), demq_num(p, "target_pressure"),
               100.0 * demq_num(p, "fraction"), demq_num(p, "steps_per_s"), eta);
        return;
    }
    long long done, total;
    demq_job_cycles(j, &done, &total);
    demq_fmt_eta(eta, sizeof eta, demq_num(p, "eta_s"));
    printf("  progress: %s, cycle %lld/%lld, phi %.5f, pressure %.5g, %.0f steps/s, ETA %s\n",
           demq_str(p, "state"), done, total, demq_num(p, "phi"), demq_num(p, "pressure"),
           demq_num(p, "steps_per_s"), eta);
}

/* ", from the start", ", resumed the jam from DEM step J" or ", resumed from step S (cycle
 * C)": cycles are steps_total / cycles steps long (schema/job.md's progress record) */
static void resume_text(json_t *j, json_t *a, char *out, size_t cap)
{
    json_t *from = json_object_get(a, "resumed_from_step"),
           *jam = json_object_get(a, "resumed_from_jam_step");
    if (!json_is_integer(from) || !json_integer_value(from)) {
        if (json_is_integer(jam))
            snprintf(out, cap, ", resumed the jam from DEM step %lld",
                     (long long)json_integer_value(jam));
        else
            snprintf(out, cap, ", from the start");
        return;
    }
    json_t *p = json_object_get(j, "progress");
    double step = (double)json_integer_value(from), total = demq_num(p, "steps_total"),
           cycles = demq_num(p, "cycles");
    int n = snprintf(out, cap, ", resumed from step %.0f", step);
    if (total > 0 && cycles > 0 && n > 0 && (size_t)n < cap)
        snprintf(out + n, cap - (size_t)n, " (cycle %.0f)", floor(step * cycles / total + 1e-9));
}

/* the last line of an attempt's log that is not empty: the engine's one-line error */
static int error_line(const char *log, char *out, size_t cap)
{
    FILE *f = fopen(log, "r");
    char line[1024];
    out[0] = 0;
    while (f && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\n")] = 0;
        if (line[0])
            snprintf(out, cap, "%s", line);
    }
    if (f)
        fclose(f);
    return out[0] ? 0 : -1;
}

/* an attempt run as a Slurm job: its id, node and Slurm state (schema/slurm.md), and why */
static void show_slurm_attempt(json_t *a, json_t *sl, const char *outcome, const char *how,
                               const char *from)
{
    const char *node = json_string_value(json_object_get(sl, "node")),
               *state = json_string_value(json_object_get(sl, "state")),
               *reason = json_string_value(json_object_get(sl, "reason"));
    if (reason && (!reason[0] || !strcmp(reason, "None"))) /* squeue's "no reason" */
        reason = NULL;
    json_t *id = json_object_get(sl, "job_id");
    printf("  attempt %lld: %s (Slurm job %s%lld on %s, %s%s%s%s)%s\n", demq_int(a, "n"), outcome,
           json_is_integer(id) ? "" : "?",
           json_is_integer(id) ? (long long)json_integer_value(id) : 0,
           node && node[0] ? node : "-", state ? state : "not yet seen", reason ? ", " : "",
           reason ? reason : "", how, from);
}

static void show_attempt(json_t *j, json_t *a, const char *jdir)
{
    json_t *es = json_object_get(a, "exit_status"), *sg = json_object_get(a, "term_signal");
    char how[64] = "", from[96], name[64], log[PATH_MAX], err[1024];
    long long exit_status = json_is_integer(es) ? json_integer_value(es) : -1;
    if (exit_status >= 0)
        snprintf(how, sizeof how, ", exit %lld", exit_status);
    else if (json_is_integer(sg))
        snprintf(how, sizeof how, ", signal %lld", (long long)json_integer_value(sg));
    resume_text(j, a, from, sizeof from);
    const char *outcome =
        json_is_string(json_object_get(a, "outcome")) ? demq_str(a, "outcome") : "running";
    if (!strcmp(outcome, "stopped")) /* exit 75 with no checkpoint written (schema/queue.md) */
        outcome = json_is_integer(json_object_get(a, "resumed_from_step")) ||
                          json_is_integer(json_object_get(a, "resumed_from_jam_step"))
                      ? "stopped, nothing saved"
                      : "stopped, started over";
    json_t *sl = json_object_get(a, "slurm");
    if (json_is_object(sl))
        show_slurm_attempt(a, sl, outcome, how, from);
    else
        printf("  attempt %lld: %s (pid %lld on %s%s)%s\n", demq_int(a, "n"), outcome,
               demq_int(a, "pid"), demq_str(a, "host"), how, from);
    if (demq_attempt_log_name(name, sizeof name, demq_int(a, "n")) ||
        demq_path_join(log, sizeof log, jdir, name))
        return;
    if (exit_status > 0 && exit_status != DEMQ_EXIT_CHECKPOINTED &&
        !error_line(log, err, sizeof err))
        printf("    error: %s\n", err);
    printf("    log %s\n", log);
}

int demq_cmd_show(struct demq_ctx *ctx, int argc, char **argv)
{
    char **pos;
    int n_pos, rc = demq_parse_opts(ctx, argc, argv, NULL, 1, &pos, &n_pos);
    if (rc)
        return demq_parsed(rc);
    if (n_pos != 1)
        return demq_usage_error(ctx, "which job? give one id or key");
    json_t *j;
    if ((rc = demq_get_job(ctx, pos[0], &j)))
        return rc;
    char dir[PATH_MAX], jdir[PATH_MAX];
    if (!(rc = demq_daemon_state_dir(ctx, dir, sizeof dir)))
        rc = demq_job_dir(jdir, sizeof jdir, dir, j);
    if (rc) {
        json_decref(j);
        return rc;
    }
    json_object_set_new(j, "dir", json_string(jdir));
    if (ctx->is_json) {
        json_t *o = json_pack("{s:O}", "job", j);
        demq_print_json(o);
        json_decref(o);
    } else {
        show_params(j);
        show_progress(j);
        size_t i;
        json_t *a;
        json_array_foreach(json_object_get(j, "attempts_list"), i, a) show_attempt(j, a, jdir);
        printf("  directory %s\n", jdir);
    }
    json_decref(j);
    return 0;
}
