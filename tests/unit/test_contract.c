/* test_contract.c - the contract the three programs share (schema/contract/): each job
 * parameter's validation from JSON and from command-line text, the checks across fields, the
 * canonical form (what makes two submissions the same job) and the key, params.json and its
 * conflicts, the cycle-list and number parsers, exit outcomes and file names. */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "contract.h"

static int set_json(struct demq_job_params *p, const char *name, const char *json)
{
    char err[256];
    json_t *v = json_loads(json, JSON_DECODE_ANY, NULL);
    const struct demq_param *def = demq_param_by_name(name);
    int rc = def ? demq_job_params_set_json(p, def, name, v, err, sizeof err) : -ENOENT;
    json_decref(v);
    return rc;
}

static int set_text(struct demq_job_params *p, const char *option, const char *text, char *err)
{
    const struct demq_param *def = demq_param_by_option(option);
    return def ? demq_job_params_set_text(p, def, option, text, err, 256) : -ENOENT;
}

static void base(struct demq_job_params *p)
{
    demq_job_params_init(p);
    set_json(p, "mu", "0.1");
    set_json(p, "gamma", "0.05");
    set_json(p, "seed", "1");
}

static char *key_of(struct demq_job_params *p, const char *version, char key[DEMQ_KEY_LEN + 1])
{
    char *c = demq_job_params_canonical(p, version);
    demq_job_params_key(c, key);
    return c;
}

static void test_validation(void)
{
    struct demq_job_params p;
    char err[256];
    base(&p);
    CHECK_EQ_INT(demq_job_params_check(&p, 0, err, sizeof err), 0);
    CHECK_EQ_INT(set_json(&p, "mu", "-0.1"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "mu", "0"), 0);
    CHECK_EQ_INT(set_json(&p, "mu", "\"0.1\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "gamma", "0"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "gamma", "1.0000001"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "gamma", "1"), 0);
    CHECK_EQ_INT(set_json(&p, "n", "63"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "n", "64"), 0);
    CHECK_EQ_INT(set_json(&p, "n", "10000001"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "n", "1e3"), -EINVAL); /* a real, not an integer */
    CHECK_EQ_INT(set_json(&p, "seed", "-1"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "pressure", "0"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "pressure", "1e308"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "inertial_number", "2"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "cycles", "0"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "cycles", "10001"), -EDOM);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"10,100-102\""), 0);
    CHECK_EQ_INT(p.n_hires, 4);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"10;rm\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"5-3\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"1--2\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\",,\""), -EINVAL);
    CHECK_EQ_INT(p.n_hires, 4); /* a refused value changes nothing */
    CHECK_EQ_INT(set_json(&p, "packing", "\"/abs/p.h5\""), 0);
    CHECK_EQ_INT(set_json(&p, "packing", "\"\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "bogus", "1"), -ENOENT);
    demq_job_params_release(&p);
    base(&p);
    set_json(&p, "cycles", "3");
    CHECK_EQ_INT(demq_job_params_check(&p, 0, err, sizeof err), 0);
    set_json(&p, "strain", "600");
    CHECK_EQ_INT(demq_job_params_check(&p, 0, err, sizeof err), -EINVAL); /* both */
    demq_job_params_init(&p);
    CHECK_EQ_INT(demq_job_params_check(&p, 0, err, sizeof err), -EINVAL); /* mu, gamma, seed */
    /* a high-resolution cycle outside the run is refused at the check, as the engine would */
    base(&p);
    set_json(&p, "cycles", "5");
    set_json(&p, "hires_cycles", "\"2,5\"");
    CHECK_EQ_INT(demq_job_params_check(&p, 0, err, sizeof err), -EINVAL);
    CHECK(strstr(err, "hires cycle 5") != NULL);
    demq_job_params_release(&p);
    CHECK(demq_is_valid_name("sweep-1.a_b"));
    CHECK(!demq_is_valid_name(""));
    CHECK(!demq_is_valid_name("a b"));
    CHECK(!demq_is_valid_name(".."));
    CHECK(!demq_is_valid_name("."));
}

/* command-line text: a usage error (-EINVAL) for text that is no value, a range error (-EDOM)
 * for a value the job cannot have, messages naming the option as typed */
static void test_text(void)
{
    struct demq_job_params p;
    char err[256];
    demq_job_params_init(&p);
    CHECK_EQ_INT(set_text(&p, "--mu", "abc", err), -EINVAL);
    CHECK(strstr(err, "--mu expects a number") != NULL);
    CHECK_EQ_INT(set_text(&p, "--mu", "nan", err), -EDOM);
    CHECK_EQ_INT(set_text(&p, "--gamma", "inf", err), -EDOM);
    CHECK(strstr(err, "--gamma") && strstr(err, "Gamma"));
    CHECK_EQ_INT(set_text(&p, "--gamma", "1.5", err), -EDOM);
    CHECK_EQ_INT(set_text(&p, "--gamma", " 0.1", err), -EINVAL); /* no leading blank */
    CHECK_EQ_INT(set_text(&p, "--gamma", "0.1x", err), -EINVAL);
    CHECK_EQ_INT(set_text(&p, "--gamma", "0.1", err), 0);
    CHECK_EQ_INT(set_text(&p, "--seed", "-1", err), -EINVAL);
    CHECK_EQ_INT(set_text(&p, "--seed", "18446744073709551616", err), -EINVAL);
    CHECK_EQ_INT(set_text(&p, "--n", "20", err), -EDOM);
    CHECK_EQ_INT(set_text(&p, "--hires-cycles", "3-1", err), -EINVAL);
    CHECK(strstr(err, "--hires-cycles") != NULL);
    CHECK_EQ_INT(demq_job_params_check(&p, 1, err, sizeof err), -EINVAL);
    CHECK(!strcmp(err, "--mu is required"));
    CHECK_EQ_INT(set_text(&p, "--mu", "0.5", err), 0);
    CHECK_EQ_INT(set_text(&p, "--seed", "7", err), 0);
    CHECK_EQ_INT(demq_job_params_check(&p, 1, err, sizeof err), 0);
    demq_job_params_release(&p);
}

static void test_cycles(void)
{
    static const char *const bad[] = {
        "",       ",",  ",,", "7,",  ",7",   "5-3", "1--2",
        "1-",     "-1", "a",  "1 2", "1,,2", "+1",  "99999999999999999999",
        "0-10001"};
    char err[160];
    uint64_t *list;
    size_t n;
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int rc = demq_cycles_parse(bad[i], &list, &n, err, sizeof err);
        if (rc != -EINVAL)
            printf("  '%s' was accepted\n", bad[i]);
        CHECK_EQ_INT(rc, -EINVAL);
    }
    CHECK_EQ_INT(demq_cycles_parse("7,3-5,4,0-10000", &list, &n, err, sizeof err), 0);
    CHECK_EQ_INT(n, 10001);
    CHECK_EQ_INT(list[0], 0);
    CHECK_EQ_INT(list[10000], 10000);
    free(list);
    CHECK_EQ_INT(demq_cycles_parse("12,3-4,3", &list, &n, err, sizeof err), 0);
    CHECK_EQ_INT(n, 3);
    CHECK(n == 3 && list[0] == 3 && list[1] == 4 && list[2] == 12);
    free(list);
}

/* the engine's quarter cycle (engine/protocol/shear.c calls this): round(81695.37) at the paper's
 * Gamma 0.05, I 2e-4, P 4e-3 and the engine's dt; at least 1; 0 past 1e15 */
static void test_steps(void)
{
    const double dt = 0.048385202618402484; /* demq-engine bench's "dt" */
    CHECK_EQ_INT((long long)demq_shear_quarter_steps(0.05, 2e-4, 4e-3, dt), 81695);
    CHECK_EQ_INT((long long)demq_shear_quarter_steps(0.05, 1e-2, 4e-3, dt), 1634);
    CHECK_EQ_INT((long long)demq_shear_quarter_steps(1e-9, 1.0, 1.0, dt), 1);
    CHECK_EQ_INT((long long)demq_shear_quarter_steps(1.0, 1e-12, 1e-12, 1e-3), 0);
    struct demq_job_params p;
    demq_job_params_init(&p);
    p.gamma = 0.01; /* strain 600: 15000 cycles, capped at 10000 */
    CHECK_EQ_INT((long long)demq_job_params_steps(&p, dt), 4LL * 16339 * 10000);
    p.cycles = 3;
    p.gamma = 0.05;
    CHECK_EQ_INT((long long)demq_job_params_steps(&p, dt), 4LL * 81695 * 3);
    demq_job_params_release(&p);
}

static void test_numbers(void)
{
    double x;
    uint64_t u;
    CHECK_EQ_INT(demq_parse_real("1e-3", &x), 0);
    CHECK(x == 1e-3);
    CHECK_EQ_INT(demq_parse_real("nan", &x), -EDOM);
    CHECK_EQ_INT(demq_parse_real("-inf", &x), -EDOM);
    CHECK_EQ_INT(demq_parse_real("1e999", &x), -EDOM);
    CHECK_EQ_INT(demq_parse_real("", &x), -EINVAL);
    CHECK_EQ_INT(demq_parse_real("1,5", &x), -EINVAL);
    CHECK_EQ_INT(demq_parse_u64("18446744073709551615", &u), 0);
    CHECK(u == UINT64_MAX);
    CHECK_EQ_INT(demq_parse_u64("1.0", &u), -EINVAL);
    CHECK_EQ_INT(demq_parse_u64(" 1", &u), -EINVAL);
}

static void test_canonical(void)
{
    struct demq_job_params a, b;
    char ka[DEMQ_KEY_LEN + 1], kb[DEMQ_KEY_LEN + 1];
    base(&a);
    base(&b);
    set_json(&b, "mu", "0.10"); /* the same double */
    set_json(&b, "n", "5000");  /* the default, given */
    char *ca = key_of(&a, "0.1.0", ka), *cb = key_of(&b, "0.1.0", kb);
    CHECK(!strcmp(ca, cb));
    CHECK(!strcmp(ka, kb));
    CHECK_EQ_INT(strlen(ka), DEMQ_KEY_LEN);
    /* the identity of the jobs already in users' queues: this text and key must never change */
    CHECK(!strcmp(ca, "{\"engine_version\":\"0.1.0\",\"gamma\":0.050000000000000003,"
                      "\"hires_cycles\":null,\"inertial_number\":0.00020000000000000001,"
                      "\"mu\":0.10000000000000001,\"n\":5000,\"packing\":null,"
                      "\"pressure\":0.0040000000000000001,\"seed\":1,\"strain\":600.0}"));
    CHECK(!strcmp(ka, "599b2b67ecce1301"));
    free(cb);
    /* integer 1 and real 1.0 are the same Gamma */
    set_json(&b, "gamma", "1");
    set_json(&a, "gamma", "1.0");
    free(ca);
    ca = key_of(&a, "0.1.0", ka);
    cb = key_of(&b, "0.1.0", kb);
    CHECK(!strcmp(ka, kb));
    free(ca);
    free(cb);
    /* every API parameter is part of the identity, the engine version too */
    static const char *const changes[][2] = {{"mu", "0.10000000000000002"},
                                             {"gamma", "0.5"},
                                             {"seed", "2"},
                                             {"n", "256"},
                                             {"pressure", "1e-3"},
                                             {"inertial_number", "1e-2"},
                                             {"cycles", "3"},
                                             {"strain", "100"},
                                             {"hires_cycles", "\"10\""},
                                             {"packing", "\"/p.h5\""}};
    base(&a);
    ca = key_of(&a, "0.1.0", ka);
    for (size_t i = 0; i < sizeof changes / sizeof changes[0]; i++) {
        base(&b);
        CHECK_EQ_INT(set_json(&b, changes[i][0], changes[i][1]), 0);
        cb = key_of(&b, "0.1.0", kb);
        if (!strcmp(ka, kb))
            printf("  %s=%s does not change the key\n", changes[i][0], changes[i][1]);
        CHECK(strcmp(ka, kb) != 0);
        free(cb);
        demq_job_params_release(&b);
    }
    base(&b);
    cb = key_of(&b, "0.2.0", kb);
    CHECK(strcmp(ka, kb) != 0);
    free(ca);
    free(cb);
    demq_job_params_release(&a);
    /* FNV-1a 64 of a known text */
    demq_job_params_key("a", ka);
    CHECK(!strcmp(ka, "af63dc4c8601ec8c"));
}

/* params.json: written, read back to the same values, and a command line that differs from
 * it is named */
static void test_file(void)
{
    struct demq_job_params p, q, cli;
    char err[256];
    base(&p);
    set_json(&p, "gamma", "0.02");
    set_json(&p, "hires_cycles", "\"3,1\"");
    set_json(&p, "packing", "\"/x/p.h5\"");
    json_t *f = demq_job_params_file(&p, "0.1.0");
    CHECK(f != NULL);
    CHECK_EQ_INT(json_integer_value(json_object_get(f, "cycles")), 7500); /* 600 / (4 * 0.02) */
    CHECK(json_number_value(json_object_get(f, "strain")) == 600.0);
    demq_job_params_init(&q);
    CHECK_EQ_INT(demq_job_params_from_file(&q, f, err, sizeof err), 0);
    CHECK(q.mu == p.mu && q.gamma == p.gamma && q.seed == p.seed && q.n == p.n);
    CHECK(q.n_hires == 2 && q.hires[0] == 1 && q.hires[1] == 3);
    CHECK(q.packing && !strcmp(q.packing, "/x/p.h5"));
    demq_job_params_init(&cli);
    CHECK_EQ_INT(set_text(&cli, "--gamma", "0.02", err), 0);
    CHECK_EQ_INT(set_text(&cli, "--cycles", "7500", err), 0);
    CHECK_EQ_INT(demq_job_params_conflict(&q, &cli, err, sizeof err), 0);
    CHECK_EQ_INT(set_text(&cli, "--gamma", "0.05", err), 0);
    CHECK_EQ_INT(demq_job_params_conflict(&q, &cli, err, sizeof err), -EINVAL);
    CHECK(strstr(err, "--gamma 0.05") && strstr(err, "conflicts"));
    demq_job_params_release(&cli);
    demq_job_params_init(&cli);
    CHECK_EQ_INT(set_text(&cli, "--hires-cycles", "1,3", err), 0);
    CHECK_EQ_INT(demq_job_params_conflict(&q, &cli, err, sizeof err), 0);
    CHECK_EQ_INT(set_text(&cli, "--hires-cycles", "1-3", err), 0);
    CHECK_EQ_INT(demq_job_params_conflict(&q, &cli, err, sizeof err), -EINVAL);
    json_object_del(f, "mu");
    struct demq_job_params r;
    demq_job_params_init(&r);
    CHECK_EQ_INT(demq_job_params_from_file(&r, f, err, sizeof err), -EINVAL);
    CHECK(strstr(err, "'mu'") != NULL);
    json_decref(f);
    demq_job_params_release(&r);
    demq_job_params_release(&cli);
    demq_job_params_release(&q);
    demq_job_params_release(&p);
}

static void test_job_files(void)
{
    char name[64];
    uint64_t step;
    CHECK_EQ_INT(demq_exit_outcome(0, 0), DEMQ_OUTCOME_SUCCEEDED);
    CHECK_EQ_INT(demq_exit_outcome(75, 0), DEMQ_OUTCOME_CHECKPOINTED);
    CHECK_EQ_INT(demq_exit_outcome(64, 0), DEMQ_OUTCOME_REFUSED);
    CHECK_EQ_INT(demq_exit_outcome(65, 0), DEMQ_OUTCOME_REFUSED);
    CHECK_EQ_INT(demq_exit_outcome(1, 0), DEMQ_OUTCOME_CRASHED);
    CHECK_EQ_INT(demq_exit_outcome(0, 9), DEMQ_OUTCOME_CRASHED);
    /* a second engine on a job directory: its own status, neither a crash nor a refusal */
    CHECK_EQ_INT(DEMQ_EXIT_LOCKED, 69);
    CHECK_EQ_INT(demq_exit_outcome(DEMQ_EXIT_LOCKED, 0), DEMQ_OUTCOME_LOCKED);
    CHECK_EQ_INT(demq_exit_outcome(DEMQ_EXIT_LOCKED, 9), DEMQ_OUTCOME_CRASHED);
    CHECK(!strcmp(demq_exit_reason(DEMQ_EXIT_LOCKED), "job directory in use by another engine"));
    CHECK(strcmp(demq_exit_reason(DEMQ_EXIT_LOCKED), demq_exit_reason(DEMQ_EXIT_INTERNAL)));
    CHECK_EQ_INT(demq_checkpoint_name(name, sizeof name, 42), 0);
    CHECK(!strcmp(name, "ckpt-000000000042.h5"));
    CHECK_EQ_INT(demq_checkpoint_step(name, &step), 1);
    CHECK_EQ_INT(step, 42);
    CHECK_EQ_INT(demq_checkpoint_step("ckpt-000000000042.h5.tmp", &step), 0);
    CHECK_EQ_INT(demq_checkpoint_step("ckpt-000000000042.h5.damaged", &step), 0);
    CHECK_EQ_INT(demq_checkpoint_step("ckpt-00000000004x.h5", &step), 0);
    CHECK_EQ_INT(demq_checkpoint_step("ckpt-1.h5", &step), 0);
    CHECK_EQ_INT(demq_checkpoint_name(name, 10, 42), -ENAMETOOLONG);
    /* a jam checkpoint's user block names its DEM step (schema/checkpoint.md) */
    char ub[DEMQ_CKPT_USERBLOCK];
    memset(ub, 0, sizeof ub);
    snprintf(ub, sizeof ub, "%ssize 9000\ncrc32 0badf00d\njam_step 123456\n", DEMQ_CKPT_MAGIC);
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, sizeof ub, &step), 1);
    CHECK_EQ_INT(step, 123456);
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, strlen(ub) - 1, &step), 0); /* cut */
    ub[0] = 'x'; /* not a checkpoint's block */
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, sizeof ub, &step), 0);
    snprintf(ub, sizeof ub, "%ssize 9000\ncrc32 0badf00d\n", DEMQ_CKPT_MAGIC); /* a shear one */
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, sizeof ub, &step), 0);
    snprintf(ub, sizeof ub, "%ssize 1\ncrc32 0\njam_step 12x\n", DEMQ_CKPT_MAGIC);
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, sizeof ub, &step), 0);
    snprintf(ub, sizeof ub, "%ssize 1\ncrc32 0\njam_step 99999999999999999999\n", DEMQ_CKPT_MAGIC);
    CHECK_EQ_INT(demq_ckpt_userblock_jam_step(ub, sizeof ub, &step), 0); /* past 2^64 */
    char small[8];
    CHECK_EQ_INT(demq_path_join(small, sizeof small, "abc", "def"), 0);
    CHECK(!strcmp(small, "abc/def"));
    CHECK_EQ_INT(demq_path_join(small, sizeof small, "abcd", "def"), -ENAMETOOLONG);
    CHECK(small[0] == 0);
    struct demq_progress pr = {.state = DEMQ_PROGRESS_RUNNING, .cycle = 2, .phi = 0.84};
    json_t *o = demq_progress_json(&pr, 1);
    CHECK(o && !strcmp(json_string_value(json_object_get(o, "state")), "running"));
    CHECK(json_real_value(json_object_get(o, "phi")) == 0.84);
    json_decref(o);
    o = demq_progress_json(&pr, 0);
    CHECK(o && json_object_size(o) == 2);
    json_decref(o);
}

int main(void)
{
    test_validation();
    test_text();
    test_cycles();
    test_numbers();
    test_steps();
    test_canonical();
    test_file();
    test_job_files();
    return CHECK_SUMMARY();
}
