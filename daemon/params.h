/* params.h - a job's parameters as the daemon sees them: validated from JSON, put in canonical
 * form, hashed into the job's key. Pure functions (no loop, no database), unit-tested. */
#ifndef DEMQD_PARAMS_H
#define DEMQD_PARAMS_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

#define DEMQ_N_MIN 64
#define DEMQ_N_MAX 10000000
#define DEMQ_CYCLES_MAX 10000 /* the engine's cap */
#define DEMQ_DEFAULT_STRAIN 600.0
#define DEMQ_KEY_LEN 16 /* hex digits */

struct demq_params {
    double mu, gamma, pressure, inertial_number;
    uint64_t seed, n;
    uint64_t cycles; /* 0: the length is strain */
    double strain;   /* used when cycles == 0 */
    int has_strain;
    char hires_cycles[256];
    char packing[4096];
    char engine_version[64];
};

void demq_params_init(struct demq_params *p, const char *engine_version);
/* One field from a JSON value; -ENOENT if name is not a job parameter, -EINVAL (message in
 * err) if the value is wrong. */
int demq_params_set(struct demq_params *p, const char *name, json_t *value, char *err,
                    size_t n_err);
/* After all fields: checks across fields (cycles and strain not both). */
int demq_params_check(const struct demq_params *p, char *err, size_t n_err);
/* Canonical form: compact JSON, sorted keys, reals printed exactly; caller frees. */
char *demq_params_canonical(const struct demq_params *p);
/* The key: FNV-1a 64 of the canonical text, 16 lower-case hex digits. */
void demq_params_key(const char *canonical, char key[DEMQ_KEY_LEN + 1]);
int demq_is_valid_name(const char *s);

#endif
