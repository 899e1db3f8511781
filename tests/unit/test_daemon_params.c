/* test_daemon_params.c - the daemon's job parameters (daemon/params.c): validation of each
 * field, the canonical form (what makes two submissions the same job) and the key. */
#include <errno.h>
#include <string.h>

#include "check.h"
#include "params.h"

static int set_json(struct demq_params *p, const char *name, const char *json)
{
    char err[256];
    json_t *v = json_loads(json, JSON_DECODE_ANY, NULL);
    int rc = demq_params_set(p, name, v, err, sizeof err);
    json_decref(v);
    return rc;
}

static void base(struct demq_params *p)
{
    demq_params_init(p, "0.1.0");
    set_json(p, "mu", "0.1");
    set_json(p, "gamma", "0.05");
    set_json(p, "seed", "1");
}

static char *key_of(struct demq_params *p, char key[DEMQ_KEY_LEN + 1])
{
    char *c = demq_params_canonical(p);
    demq_params_key(c, key);
    return c;
}

static void test_validation(void)
{
    struct demq_params p;
    char err[256];
    base(&p);
    CHECK_EQ_INT(demq_params_check(&p, err, sizeof err), 0);
    CHECK_EQ_INT(set_json(&p, "mu", "-0.1"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "mu", "0"), 0);
    CHECK_EQ_INT(set_json(&p, "mu", "\"0.1\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "gamma", "0"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "gamma", "1.0000001"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "gamma", "1"), 0);
    CHECK_EQ_INT(set_json(&p, "n", "63"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "n", "64"), 0);
    CHECK_EQ_INT(set_json(&p, "n", "10000001"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "n", "1e3"), -EINVAL); /* a real, not an integer */
    CHECK_EQ_INT(set_json(&p, "seed", "-1"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "pressure", "0"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "inertial_number", "2"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "cycles", "0"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "cycles", "10001"), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"10,100-102\""), 0);
    CHECK_EQ_INT(set_json(&p, "hires_cycles", "\"10;rm\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "packing", "\"rel/p.h5\""), -EINVAL);
    CHECK_EQ_INT(set_json(&p, "packing", "\"/abs/p.h5\""), 0);
    CHECK_EQ_INT(set_json(&p, "bogus", "1"), -ENOENT);
    base(&p);
    set_json(&p, "cycles", "3");
    CHECK_EQ_INT(demq_params_check(&p, err, sizeof err), 0);
    set_json(&p, "strain", "600");
    CHECK_EQ_INT(demq_params_check(&p, err, sizeof err), -EINVAL); /* both */
    demq_params_init(&p, "0.1.0");
    CHECK_EQ_INT(demq_params_check(&p, err, sizeof err), -EINVAL); /* mu, gamma, seed needed */
    CHECK(demq_is_valid_name("sweep-1.a_b"));
    CHECK(!demq_is_valid_name(""));
    CHECK(!demq_is_valid_name("a b"));
}

static void test_canonical(void)
{
    struct demq_params a, b;
    char ka[DEMQ_KEY_LEN + 1], kb[DEMQ_KEY_LEN + 1];
    base(&a);
    base(&b);
    set_json(&b, "mu", "0.10"); /* the same double */
    set_json(&b, "n", "5000");  /* the default, given */
    char *ca = key_of(&a, ka), *cb = key_of(&b, kb);
    CHECK(!strcmp(ca, cb));
    CHECK(!strcmp(ka, kb));
    CHECK_EQ_INT(strlen(ka), DEMQ_KEY_LEN);
    printf("  note: %s -> %s\n", ca, ka);
    free(cb);
    /* integer 1 and real 1.0 are the same Gamma */
    set_json(&b, "gamma", "1");
    set_json(&a, "gamma", "1.0");
    free(ca);
    ca = key_of(&a, ka);
    cb = key_of(&b, kb);
    CHECK(!strcmp(ka, kb));
    free(ca);
    free(cb);
    /* every parameter is part of the identity, the engine version too */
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
    ca = key_of(&a, ka);
    for (size_t i = 0; i < sizeof changes / sizeof changes[0]; i++) {
        base(&b);
        CHECK_EQ_INT(set_json(&b, changes[i][0], changes[i][1]), 0);
        cb = key_of(&b, kb);
        if (!strcmp(ka, kb))
            printf("  %s=%s does not change the key\n", changes[i][0], changes[i][1]);
        CHECK(strcmp(ka, kb) != 0);
        free(cb);
    }
    demq_params_init(&b, "0.2.0");
    set_json(&b, "mu", "0.1");
    set_json(&b, "gamma", "0.05");
    set_json(&b, "seed", "1");
    cb = key_of(&b, kb);
    CHECK(strcmp(ka, kb) != 0);
    free(ca);
    free(cb);
    /* FNV-1a 64 of a known text */
    demq_params_key("a", ka);
    CHECK(!strcmp(ka, "af63dc4c8601ec8c"));
}

int main(void)
{
    test_validation();
    test_canonical();
    printf("%d passed, %d failed\n", check_n_passed, check_n_failed);
    return check_n_failed != 0;
}
