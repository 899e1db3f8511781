/* dryrun.c - demq sweep --dry-run: what a sweep would cost, submitting nothing and talking to no
 * daemon. The DEM steps are the contract's (cycles from the strain, 4 n_q steps a cycle, n_q the
 * engine's formula, with the engine's own dt); the speed is measured here by a short
 * `demq-engine bench` (one thread). Jamming and the shear's own overheads (barostat, frames,
 * checkpoints) are not counted. */
#include "demq.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* $DEMQ_ENGINE, else demq-engine beside demq or in ../engine/ (a build tree) */
static int find_engine(char *out, size_t cap)
{
    const char *e = getenv("DEMQ_ENGINE");
    char self[PATH_MAX];
    if (e && *e) {
        snprintf(out, cap, "%s", e);
        return access(out, X_OK);
    }
    if (demq_self_dir(self, sizeof self))
        return -1;
    snprintf(out, cap, "%.3000s/demq-engine", self);
    if (!access(out, X_OK))
        return 0;
    snprintf(out, cap, "%.3000s/../engine/demq-engine", self);
    return access(out, X_OK);
}

/* argv's standard output, parsed as one JSON object; NULL if it failed */
static json_t *run_json(char *const argv[])
{
    int fd[2];
    fflush(stdout);
    if (pipe(fd))
        return NULL;
    pid_t pid = fork();
    if (pid == 0) {
        dup2(fd[1], 1);
        close(fd[0]);
        close(fd[1]);
        execv(argv[0], argv);
        fprintf(stderr, "demq: cannot run '%s': %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    close(fd[1]);
    FILE *f = pid > 0 ? fdopen(fd[0], "r") : NULL;
    json_error_t e;
    json_t *out = f ? json_loadf(f, JSON_DISABLE_EOF_CHECK, &e) : NULL;
    if (f)
        fclose(f);
    else
        close(fd[0]);
    int status = 0;
    if (pid > 0 && (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status))) {
        json_decref(out);
        out = NULL;
    }
    return out;
}

/* about 2e7 particle-steps (a second or so), one thread, at the sweep's N, skin and mu */
static json_t *bench(const char *engine, const struct demq_job_params *p, double mu)
{
    char n[32], steps[32], warmup[32], mus[40], skin[40];
    uint64_t k = 20000000 / (p->n ? p->n : 1);
    k = k < 200 ? 200 : k > 20000 ? 20000 : k;
    snprintf(n, sizeof n, "%llu", (unsigned long long)p->n);
    snprintf(steps, sizeof steps, "%llu", (unsigned long long)k);
    snprintf(warmup, sizeof warmup, "%llu", (unsigned long long)(k / 10));
    snprintf(mus, sizeof mus, "%.17g", mu);
    snprintf(skin, sizeof skin, "%.17g", p->skin);
    char *const argv[] = {(char *)engine, "bench",    "--n",       n,      "--steps",
                          steps,          "--warmup", warmup,      "--mu", mus,
                          "--skin",       skin,       "--threads", "1",    NULL};
    return run_json(argv);
}

/* /proc/cpuinfo's first "model name" */
static void cpu_model(char *out, size_t cap)
{
    char line[512];
    FILE *f = fopen("/proc/cpuinfo", "r");
    snprintf(out, cap, "unknown CPU");
    while (f && fgets(line, sizeof line, f)) {
        char *colon = strchr(line, ':');
        if (!strncmp(line, "model name", 10) && colon) {
            colon[strcspn(colon, "\n")] = 0;
            snprintf(out, cap, "%s", colon + 1 + (colon[1] == ' '));
            break;
        }
    }
    if (f)
        fclose(f);
}

struct cost {
    long long jobs;
    double steps, core_hours, ns;
    json_t *per_gamma; /* [{gamma, cycles, capped, steps_per_job}] */
};

/* steps per job for each Gamma of the grid (the other parameters are the sweep's) */
static void count_steps(struct cost *c, json_t *req, struct demq_job_params *p, double dt)
{
    const size_t n_mu = json_array_size(json_object_get(req, "mu")),
                 n_seeds = json_array_size(json_object_get(req, "seeds"));
    json_t *gammas = json_object_get(req, "gamma"), *g;
    size_t i;
    c->per_gamma = json_array();
    c->jobs = (long long)n_mu * (long long)n_seeds * (long long)json_array_size(gammas);
    c->steps = 0.0;
    json_array_foreach(gammas, i, g)
    {
        int is_capped;
        p->gamma = json_real_value(g);
        const uint64_t cycles = demq_job_params_cycles(p, &is_capped);
        const double steps = demq_job_params_steps(p, dt);
        c->steps += steps * (double)(n_mu * n_seeds);
        json_array_append_new(c->per_gamma, json_pack("{s:f, s:I, s:b, s:f}", "gamma", p->gamma,
                                                      "cycles", (json_int_t)cycles, "capped",
                                                      is_capped, "steps_per_job", steps));
    }
}

static void print_cost(json_t *req, const struct demq_job_params *p, const struct cost *c,
                       json_t *b, const char *cpu)
{
    printf("sweep %s (dry run: nothing submitted): %lld jobs = %zu mu x %zu Gamma x %zu seeds, "
           "N %llu\n",
           demq_str(req, "name"), c->jobs, json_array_size(json_object_get(req, "mu")),
           json_array_size(json_object_get(req, "gamma")),
           json_array_size(json_object_get(req, "seeds")), (unsigned long long)p->n);
    size_t i;
    json_t *g;
    json_array_foreach(c->per_gamma, i, g)
    {
        printf("  Gamma %-8g %6lld cycles%s, %.3g steps a job\n", demq_num(g, "gamma"),
               demq_int(g, "cycles"), json_is_true(json_object_get(g, "capped")) ? " (capped)" : "",
               demq_num(g, "steps_per_job"));
    }
    printf("  steps     %.4g DEM steps of shear in all, %.4g particle-steps\n", c->steps,
           c->steps * (double)p->n);
    printf("  speed     %.3g ns per particle-step (demq-engine bench: N %lld, mu %g, 1 thread, "
           "kernel %s) on %s\n",
           c->ns, demq_int(b, "n"), demq_num(b, "mu"), demq_str(b, "kernel"), cpu);
    printf("  cost      %.4g core-hours of shear (not counted: jamming, one per job; the "
           "barostat, frames, checkpoints)\n",
           c->core_hours);
}

static json_t *cost_json(json_t *req, const struct demq_job_params *p, const struct cost *c,
                         json_t *b, const char *cpu)
{
    return json_pack("{s:b, s:s, s:I, s:O, s:f, s:f, s:{s:f, s:s, s:I, s:f, s:s}, s:f}", "dry_run",
                     1, "name", demq_str(req, "name"), "jobs", (json_int_t)c->jobs, "gamma",
                     c->per_gamma, "steps", c->steps, "particle_steps", c->steps * (double)p->n,
                     "speed", "ns_per_particle_step", c->ns, "kernel", demq_str(b, "kernel"),
                     "bench_n", (json_int_t)demq_int(b, "n"), "bench_mu", demq_num(b, "mu"), "cpu",
                     cpu, "core_hours", c->core_hours);
}

int demq_sweep_dry_run(struct demq_ctx *ctx, json_t *req, struct demq_job_params *p)
{
    char engine[PATH_MAX], cpu[256];
    if (find_engine(engine, sizeof engine)) {
        fprintf(stderr, "demq: --dry-run needs demq-engine ($DEMQ_ENGINE, beside demq or in "
                        "../engine/) to measure its speed\n");
        return DEMQ_RC_FAILED;
    }
    json_t *mus = json_object_get(req, "mu");
    const double mu = json_real_value(json_array_get(mus, json_array_size(mus) / 2));
    json_t *b = bench(engine, p, mu);
    /* the CPU time per particle-step where the engine says it (a shared core's wall time
     * counts the other work too), else the wall time */
    json_t *ns_cpu = json_object_get(b, "ns_per_particle_step_cpu");
    const double ns = json_is_number(ns_cpu) ? json_number_value(ns_cpu)
                                             : demq_num(b, "ns_per_particle_step"),
                 dt = demq_num(b, "dt");
    if (!b || !(ns > 0.0) || !(dt > 0.0)) {
        fprintf(stderr, "demq: '%s bench' gave no speed or time step\n", engine);
        json_decref(b);
        return DEMQ_RC_FAILED;
    }
    cpu_model(cpu, sizeof cpu);
    struct cost c = {.ns = ns};
    count_steps(&c, req, p, dt);
    c.core_hours = c.steps * (double)p->n * ns * 1e-9 / 3600.0;
    if (ctx->is_json) {
        json_t *o = cost_json(req, p, &c, b, cpu);
        demq_print_json(o);
        json_decref(o);
    } else {
        print_cost(req, p, &c, b, cpu);
    }
    json_decref(c.per_gamma);
    json_decref(b);
    return 0;
}
