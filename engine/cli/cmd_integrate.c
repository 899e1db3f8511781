/* cmd_integrate.c - demq-engine integrate: K plain DEM steps (no protocol) on a configuration
 * read from a packing file (HDF5) or a LAMMPS data file, written as either. The like-for-like
 * counterpart of the LAMMPS kit's in.nve, and what the LAMMPS cross-check runs. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "dem.h"

static const char integrate_usage[] =
    "usage: demq-engine integrate --input IN --output OUT --steps K --mu MU [--skin S]\n"
    "\n"
    "Reads a packing file (HDF5, e.g. from 'demq-engine jam'; its contact history is kept) or a\n"
    "LAMMPS data file (atom_style sphere, 2D; optional Velocities section), integrates K\n"
    "velocity-Verlet steps of the paper's contact model in the periodic box, and writes the\n"
    "final state: a packing file if OUT ends in .h5, else a LAMMPS data file (atomically:\n"
    "nothing is written on error).\n"
    "Masses are the model's, pi r^2, whatever the file's density column says.\n"
    "Prints one JSON object: n, steps, wall_s, ns_per_particle_step, kinetic_energy,\n"
    "pressure, contacts_per_particle, neighbor_builds.\n"
    "\n"
    "  --input FILE   packing (.h5) or LAMMPS data file to start from\n"
    "  --output FILE  where to write the final state (.h5: packing file)\n"
    "  --steps K      number of time steps (dt = 0.012 t_col)\n"
    "  --mu MU        friction coefficient (>= 0)\n"
    "  --skin S       neighbour-list skin (default 0.3; results do not depend on it)\n"
    "\n"
    "example: demq-engine integrate --input tests/data/lammps/jam5000.data --output final.data "
    "--steps 1000 --mu 0.1\n";

struct integrate_opts {
    const char *input, *output;
    uint64_t steps;
    double mu, skin;
    int has_steps, has_mu;
};

static int parse(int argc, char **argv, struct integrate_opts *o)
{
    *o = (struct integrate_opts){.skin = 0.3};
    const struct dem_cli_opt opts[] = {
        {"input", DEM_CLI_STRING, &o->input, NULL, NULL, NULL},
        {"output", DEM_CLI_STRING, &o->output, NULL, NULL, NULL},
        {"steps", DEM_CLI_COUNT, &o->steps, &o->has_steps, NULL, NULL},
        {"mu", DEM_CLI_REAL, &o->mu, &o->has_mu, NULL, NULL},
        {"skin", DEM_CLI_REAL, &o->skin, NULL, NULL, NULL},
        {NULL, 0, NULL, NULL, NULL, NULL}};
    int rc = dem_cli_parse("integrate", integrate_usage, argc, argv, opts, NULL);
    if (!rc && (!o->input || !o->output || !o->has_steps || !o->has_mu))
        rc = dem_cli_fail(DEMQ_EXIT_USAGE, "integrate",
                          "--input, --output, --steps and --mu are required; see 'demq-engine "
                          "integrate --help'");
    if (!rc && !(o->mu >= 0.0))
        rc = dem_cli_fail(DEMQ_EXIT_DATAERR, "integrate", "--mu must be >= 0, got %g", o->mu);
    if (!rc && !(o->skin > 0.0))
        rc = dem_cli_fail(DEMQ_EXIT_DATAERR, "integrate", "--skin must be > 0, got %g", o->skin);
    return rc;
}

int dem_cmd_integrate(int argc, char **argv)
{
    struct integrate_opts o;
    int rc = parse(argc, argv, &o);
    if (rc)
        return rc == DEM_CLI_HELP ? 0 : rc;
    rc = dem_cli_check_writable("integrate", o.output);
    if (rc)
        return rc;
    struct dem_system s;
    struct dem_history hist;
    rc = dem_cli_read_configuration("integrate", o.input, &s, &hist);
    if (rc)
        return rc;
    dem_law_paper(&s.law, o.mu);
    int err = dem_system_setup_history(&s, o.skin, &hist);
    dem_history_release(&hist);
    if (err) {
        fprintf(stderr, "demq-engine integrate: '%s': %s\n", o.input, s.errmsg);
        dem_system_release(&s);
        return DEMQ_EXIT_DATAERR;
    }
    const double t0 = dem_clock_wall_s();
    err = dem_system_run(&s, o.steps);
    const double wall = dem_clock_wall_s() - t0;
    if (err) {
        fprintf(stderr, "demq-engine integrate: %s\n", dem_strerror(err));
        dem_system_release(&s);
        return DEMQ_EXIT_SOFTWARE;
    }
    /* a state that is not finite (or has flown out of the box) is said and never written */
    const double ke = dem_observe_kinetic(&s), pressure = dem_observe_pressure(&s);
    int is_bad = dem_system_check_state(&s) != DEM_OK;
    if (!is_bad && !(isfinite(ke) && isfinite(pressure))) {
        snprintf(s.errmsg, sizeof s.errmsg, "kinetic energy %g, pressure %g", ke, pressure);
        is_bad = 1;
    }
    if (is_bad) {
        fprintf(stderr,
                "demq-engine integrate: '%s' after %llu steps: %s (overlaps too deep or "
                "speeds too high for the time step?); '%s' not written\n",
                o.input, (unsigned long long)o.steps, s.errmsg, o.output);
        dem_system_release(&s);
        return DEMQ_EXIT_DATAERR;
    }
    const size_t len = strlen(o.output);
    if (len > 3 && !strcmp(o.output + len - 3, ".h5")) {
        struct dem_packing_info info = {.law = s.law};
        err = dem_packing_write(&s, o.output, &info);
    } else {
        err = dem_lammps_write(&s, o.output);
    }
    if (err) {
        fprintf(stderr, "demq-engine integrate: %s\n", s.errmsg);
        dem_system_release(&s);
        return DEMQ_EXIT_CANTCREAT;
    }
    json_t *out =
        json_pack("{s:s, s:s, s:s, s:I, s:I, s:f, s:f, s:f, s:f, s:f, s:I}", "command", "integrate",
                  "input", o.input, "output", o.output, "n", (json_int_t)s.n, "steps",
                  (json_int_t)o.steps, "mu", o.mu, "wall_s", wall, "ns_per_particle_step",
                  o.steps ? wall * 1e9 / ((double)o.steps * (double)s.n) : 0.0, "kinetic_energy",
                  ke, "pressure", pressure, "neighbor_builds", (json_int_t)s.nl.n_builds);
    if (out)
        json_object_set_new(out, "contacts_per_particle",
                            json_real((double)dem_observe_n_contacts(&s) / (double)s.n));
    dem_system_release(&s);
    return dem_cli_print_json(out);
}
