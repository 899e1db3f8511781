/* cmd_jam.c - demq-engine jam: a jammed packing by the paper's quasi-static isotropic
 * compression (jam.c), written as a packing file (HDF5) and optionally as a LAMMPS data file.
 * Prints one JSON object with what the packing is and what it cost. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "dem.h"

static const char jam_usage[] =
    "usage: demq-engine jam --mu MU --seed S --output FILE.h5 [--n N] [--pressure P]\n"
    "                       [--dphi D] [--write-data FILE] [--damping G] [--skin S]\n"
    "\n"
    "Makes a jammed packing of N bidisperse disks (half R = 1, half R = 1.4) by quasi-static\n"
    "isotropic compression: a random overlap-free start at phi = 0.08 from the seed, affine\n"
    "compression steps of D, each relaxed at fixed box, until the relaxed pressure is within\n"
    "2% of P (see docs/jamming.md). Same parameters and seed, same bits.\n"
    "Prints one JSON object: phi_0, z (non-rattlers), rattler_fraction, pressure, sigma_xy,\n"
    "n_compressions, n_dem_steps, wall_s, ...\n"
    "\n"
    "  --mu MU           friction coefficient (>= 0)\n"
    "  --seed S          seed of the random start (non-negative integer)\n"
    "  --output FILE     packing file to write (HDF5, layout in schema/packing.md)\n"
    "  --n N             number of disks (default 5000)\n"
    "  --pressure P      target pressure in units of k_n (default 4e-3)\n"
    "  --dphi D          compression increment (default 2e-4)\n"
    "  --write-data FILE also write the packing as a LAMMPS data file\n"
    "  --relax R         how each relaxation runs: fire (default: FIRE velocity control on the\n"
    "                    model's dynamics) or viscous (the model's dynamics plus a background\n"
    "                    damping, the protocol of engine 0.1-0.2)\n"
    "  --damping G       viscous: background damping rate (default 0.01)\n"
    "  --fire-dt-max F   fire: largest time step, in model time steps (default 10)\n"
    "  --fire-alpha-start A\n"
    "                    fire: the mixing of velocities toward the forces after each stop, in\n"
    "                    [0, 1) (default 0.01; FIRE's published 0.1 was engine 0.3.0's)\n"
    "  --skin S          neighbour-list skin (default 0.3; results do not depend on it)\n"
    "  --threads T       threads of the DEM steps (default 1; at most one per 2500 disks; the\n"
    "                    packing does not depend on it, bit for bit)\n"
    "\n"
    "example: demq-engine jam --mu 0.1 --seed 1 --n 1000 --output packing.h5\n";

static int set_relax(const struct dem_cli_opt *opt, const char *text)
{
    int *relaxation = opt->value;
    if (!strcmp(text, "fire"))
        *relaxation = DEM_JAM_FIRE;
    else if (!strcmp(text, "viscous"))
        *relaxation = DEM_JAM_VISCOUS;
    else
        return dem_cli_fail(DEMQ_EXIT_USAGE, "jam", "--relax expects fire or viscous, got '%s'",
                            text);
    return 0;
}

static int parse(int argc, char **argv, struct dem_jam_params *p, const char **output,
                 const char **data)
{
    dem_jam_defaults(p);
    *output = *data = NULL;
    int has_mu = 0, has_seed = 0;
    uint64_t n = p->n;
    const struct dem_cli_opt opts[] = {
        {"mu", DEM_CLI_REAL, &p->mu, &has_mu, NULL, NULL},
        {"seed", DEM_CLI_COUNT, &p->seed, &has_seed, NULL, NULL},
        {"output", DEM_CLI_STRING, output, NULL, NULL, NULL},
        {"n", DEM_CLI_COUNT, &n, NULL, NULL, NULL},
        {"pressure", DEM_CLI_REAL, &p->pressure, NULL, NULL, NULL},
        {"dphi", DEM_CLI_REAL, &p->dphi, NULL, NULL, NULL},
        {"write-data", DEM_CLI_STRING, data, NULL, NULL, NULL},
        {"relax", DEM_CLI_CALL, &p->relaxation, NULL, set_relax, NULL},
        {"damping", DEM_CLI_REAL, &p->damping, NULL, NULL, NULL},
        {"fire-dt-max", DEM_CLI_REAL, &p->fire_dt_max, NULL, NULL, NULL},
        {"fire-alpha-start", DEM_CLI_REAL, &p->fire_alpha_start, NULL, NULL, NULL},
        {"skin", DEM_CLI_REAL, &p->skin, NULL, NULL, NULL},
        {"threads", DEM_CLI_THREADS, &p->threads, NULL, NULL, NULL},
        {NULL, 0, NULL, NULL, NULL, NULL}};
    int rc = dem_cli_parse("jam", jam_usage, argc, argv, opts, NULL);
    if (!rc && (!has_mu || !has_seed || !*output))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "jam",
                          "--mu, --seed and --output are required; see 'demq-engine jam --help'");
    p->n = n > SIZE_MAX ? SIZE_MAX : (size_t)n;
    char msg[256];
    if (!rc && dem_jam_check(p, msg, sizeof msg))
        rc = dem_cli_fail(DEMQ_EXIT_DATAERR, "jam", "%s", msg);
    return rc;
}

int dem_cmd_jam(int argc, char **argv)
{
    struct dem_jam_params p;
    const char *output, *data;
    int rc = parse(argc, argv, &p, &output, &data);
    if (rc)
        return rc == DEM_CLI_HELP ? 0 : rc;
    /* a jam takes minutes: refuse an output that cannot be written before, not after */
    rc = dem_cli_check_writable("jam", output);
    if (!rc && data)
        rc = dem_cli_check_writable("jam", data);
    if (rc)
        return rc;
    struct dem_system s;
    struct dem_jam_result r;
    const double t0 = dem_clock_wall_s();
    int err = dem_jam(&p, &s, &r);
    const double wall = dem_clock_wall_s() - t0;
    if (err) {
        fprintf(stderr, "demq-engine jam: %s\n", s.errmsg);
        return err == DEM_EINVAL ? DEMQ_EXIT_DATAERR : DEMQ_EXIT_SOFTWARE;
    }
    struct dem_packing_info info = {.has_jam = 1, .jam = p, .result = r, .law = s.law};
    err = dem_packing_write(&s, output, &info);
    if (!err && data)
        err = dem_lammps_write(&s, data);
    if (err) {
        fprintf(stderr, "demq-engine jam: %s\n", s.errmsg);
        dem_system_release(&s);
        return DEMQ_EXIT_CANTCREAT;
    }
    json_t *out = json_pack(
        "{s:s, s:s, s:I, s:f, s:I, s:f, s:f, s:f, s:f, s:f, s:f, s:I, s:I, s:I, s:I, s:I, s:f}",
        "command", "jam", "output", output, "n", (json_int_t)s.n, "mu", p.mu, "seed",
        (json_int_t)p.seed, "phi_0", r.phi, "z", r.coord.z, "rattler_fraction",
        r.coord.rattler_fraction, "pressure", r.pressure, "target_pressure", p.pressure, "sigma_xy",
        0.5 * (r.sigma[1] + r.sigma[2]), "n_contacts", (json_int_t)r.coord.n_contacts,
        "n_compressions", (json_int_t)r.n_compressions, "n_relaxations",
        (json_int_t)r.n_relaxations, "n_bisections", (json_int_t)r.n_bisections, "n_dem_steps",
        (json_int_t)r.n_dem_steps, "wall_s", wall);
    dem_system_release(&s);
    if (out)
        json_object_set_new(out, "relaxation",
                            json_string(p.relaxation == DEM_JAM_VISCOUS ? "viscous" : "fire"));
    return dem_cli_print_json(out);
}
