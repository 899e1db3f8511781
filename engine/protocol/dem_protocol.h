/* dem_protocol.h - libdemq-protocol, the paper's protocols on top of the core (dem_core.h):
 * jammed packings by quasi-static isotropic compression (jam.c) and quasi-static cyclic shear
 * at constant pressure with its boundary layers and barostat (shear.c). No files: packings and
 * trajectories are the I/O layer's (dem_io.h). */
#ifndef DEM_PROTOCOL_H
#define DEM_PROTOCOL_H

#include "dem_core.h"

/* ---- jammed packings: quasi-static isotropic compression (MODEL.md section 4) -------- */

/* How each relaxation runs (docs/jamming.md): FIRE, the model's dynamics with its velocities
 * steered along the forces and its time step adapted (Bitzek et al. 2006), or the model's
 * dynamics plus a background viscous damping (the protocol of engine 0.1-0.2). */
enum dem_jam_relaxation { DEM_JAM_FIRE = 0, DEM_JAM_VISCOUS = 1 };

struct dem_jam_params {
    size_t n;                 /* disks, half small and half large (default 5000) */
    double mu;                /* friction */
    uint64_t seed;            /* the random start */
    double pressure;          /* target relaxed pressure (default 4e-3) */
    double pressure_tol;      /* relative band around it (default 0.02) */
    double dphi;              /* compression increment (default 2e-4) */
    double phi_fine;          /* below it, increments of dphi_coarse (default 0.7) */
    double dphi_coarse;       /* (default 20 dphi) */
    double phi_start;         /* random overlap-free start (default 0.08, must be < 0.1) */
    int relaxation;           /* enum dem_jam_relaxation (default FIRE) */
    double damping;           /* viscous: background damping rate (1/time) */
    double fire_dt_max;       /* FIRE: largest time step, in units of the model's dt */
    double fire_alpha_start;  /* FIRE: the mixing toward the forces after each stop */
    double force_tol;         /* relaxed: max |F_i| and |tau_i| / R_S below force_tol x f_mean */
    double final_force_tol;   /* the same, for the packing that is returned */
    double ke_tol;            /* relaxed: kinetic energy per disk below ke_tol x f_mean^2 / kn */
    double pressure_zero;     /* relaxed and unjammed: contact pressure below this x target */
    uint64_t max_relax_steps; /* per relaxation; beyond it the jam fails */
    double phi_max;           /* give up above this packing fraction (unreachable target) */
    double skin;
    int threads; /* threads of the DEM steps (dem_system.n_threads): same result */
};
void dem_jam_defaults(struct dem_jam_params *p);
int dem_jam_check(const struct dem_jam_params *p, char *errmsg, size_t size);

struct dem_jam_result {
    double phi, pressure, sigma[4];
    struct dem_coordination coord;
    uint64_t n_compressions; /* increments of dphi (or less, while bisecting) */
    uint64_t n_jumps;        /* contact-free stretches taken in one affine step */
    uint64_t n_relaxations, n_dem_steps;
    uint64_t n_bisections;
};
/* Makes the packing: on success s is a set-up system holding it (velocities zero, springs of
 * the touching pairs kept, background damping off). dem_jam_start + dem_jam_advance until done
 * + dem_jam_take. */
int dem_jam(const struct dem_jam_params *p, struct dem_system *s, struct dem_jam_result *r);

/* ---- the same, resumable: a jam in progress ------------------------------------------- */

enum dem_jam_phase {
    DEM_JAM_COMPRESS = 0, /* at a compression step: the last relaxation is over */
    DEM_JAM_RELAX = 1,    /* relaxing after a compression step (before: the state ahead of it) */
    DEM_JAM_BISECT = 2,   /* relaxing a bisection of the last increment, which overshot */
    DEM_JAM_FINAL = 3,    /* the pressure is in the band: relaxing to the final tolerance */
    DEM_JAM_DONE = 4
};

/* A relaxation in progress. */
struct dem_jam_relax {
    double force_tol;    /* its tolerance (force_tol, or final_force_tol) */
    uint64_t max_steps;  /* its limit */
    uint64_t k;          /* steps done; checks fall every 10 */
    double dt;           /* FIRE: the time step in use */
    double alpha;        /* FIRE: the mixing of velocities toward the forces */
    uint64_t n_positive; /* FIRE: steps since the last stop with power F . v > 0 */
};

/* Everything the protocol's next step reads: with the systems, what a checkpoint holds
 * (engine/job/ckpt.c). The system is rebuilt on load without a force evaluation
 * (dem_system_restore), so a jam resumed from a checkpoint makes the same bits. */
struct dem_jam {
    struct dem_jam_params p;
    struct dem_system s;      /* the packing being made */
    struct dem_system before; /* RELAX and BISECT: the state before the last increment */
    int has_before;
    uint32_t phase;          /* enum dem_jam_phase */
    double phi;              /* packing fraction of s, as the protocol set it */
    uint64_t k_grid;         /* phi = phi_start + k_grid dphi at the last grid step */
    double phi_before;       /* RELAX, BISECT: phi of before */
    double increment;        /* RELAX, BISECT: the increment from before */
    double lo, hi;           /* BISECT: the bracket of the increment */
    uint64_t n_bisect;       /* BISECT: trials of this bisection */
    double relaxed_pressure; /* the pressure the last relaxation ended at (0: unjammed) */
    struct dem_jam_relax rx;
    struct dem_jam_result r;
};

/* Checks p, places the disks and sets the system up: a jam at its first compression step.
 * Release jam in every case. */
int dem_jam_start(struct dem_jam *jam, const struct dem_jam_params *p);
/* Runs the protocol for about max_steps DEM steps (it stops at a relaxation check, every 10
 * steps, or when done): 1 done, 0 not yet, negative on error (message in jam->s.errmsg). */
int dem_jam_advance(struct dem_jam *jam, uint64_t max_steps);
/* The finished packing into *s (the jam gives it up; velocities zeroed, engine order,
 * observables in *r). */
int dem_jam_take(struct dem_jam *jam, struct dem_system *s, struct dem_jam_result *r);
/* An estimate of the fraction of the jam's work done, 0 to 1, for progress records: while
 * unjammed, how far phi has come from phi_fine toward the phi_0 the protocol gives at this
 * friction (test_jam_mu's, N = 200), to 0.8; once jammed, log(relaxed pressure) between
 * pressure_zero and the target, to 0.9; the final relaxation 0.95. Not a result: a guess of
 * the cost, which is spent mostly near jamming. */
double dem_jam_progress(const struct dem_jam *jam);
/* The contact pressure of s (virial of the last force evaluation over the box area). */
double dem_jam_pressure(const struct dem_jam *jam);
void dem_jam_release(struct dem_jam *jam);

/* ---- quasi-static cyclic shear at constant pressure (MODEL.md section 5; shear.c) ------ */

/* The cell: the jammed L x L packing becomes a parallelogram of width L, height H and tilt
 * gamma. Disks whose centres lie within `layer` of its edges are the boundary: driven rigidly
 * (affinely with H and gamma, zero spin), never integrated, no contacts among themselves. The
 * cell sits in a periodic container three times its size, so that no pair ever sees a periodic
 * image: the contact kernel is the periodic one, the geometry is not periodic. */
struct dem_shear_params {
    double gamma_amp;     /* strain amplitude Gamma, in (0, 1] */
    double pressure;      /* target pressure P */
    double inertial;      /* inertial number I: |gammadot| = I sqrt(P) (a = rho = 1) */
    double layer;         /* boundary layer thickness (default 4) */
    double barostat_time; /* response time tau_p of the barostat; 0: automatic (below) */
};
/* The automatic response time of the barostat (shear.c, docs/shear.md): the time the cell takes
 * to shear by 5e-4 at gammadot, within [t_col, t_acoustic]. */
double dem_shear_barostat_time(double gammadot, double t_col, double t_acoustic);
void dem_shear_defaults(struct dem_shear_params *p);
int dem_shear_check(const struct dem_shear_params *p, char *errmsg, size_t size);

/* The pressure of the mobile disks over many steps (a cycle's, or the whole run's): extremes,
 * sum and a histogram of P / P_target in DEM_SHEAR_BAND_BINS bins of DEM_SHEAR_BAND_WIDTH from
 * 0 (values outside [0, 3) counted in the first or last bin), for percentiles to 0.1% of the
 * target. */
#define DEM_SHEAR_BAND_BINS 3000
#define DEM_SHEAR_BAND_WIDTH 1e-3
struct dem_shear_band {
    double min, max, sum; /* of P (not divided by the target); min +inf, max -inf when empty */
    uint64_t n;           /* steps counted */
    uint64_t *hist;       /* DEM_SHEAR_BAND_BINS counts */
};
/* The value below which a fraction q of the counted steps lie (linear within a bin, clamped to
 * [min, max]); NaN if empty. */
double dem_shear_band_quantile(const struct dem_shear_band *b, double q, double p_target);

struct dem_shear {
    struct dem_shear_params p;
    double L, H0;                /* cell width (fixed) and initial height */
    double xc, yc;               /* cell centre in the container */
    size_t n_boundary;           /* driven disks ... */
    uint32_t *boundary;          /* ... their indices, ascending */
    double *bx0, *bY;            /* per boundary disk: x at gamma = 0 and Y = y - yc at H = H0 */
    double mobile_area_fraction; /* disk area of the mobile disks / disk area of all */
    double disk_area;            /* sum of pi R^2 over all disks */
    uint64_t n_quarter;          /* steps per quarter cycle (0 -> Gamma) */
    double dgamma;               /* strain per step, Gamma / n_quarter */
    double t_acoustic, t_cycle;  /* L / sqrt(k_n / rho) and 4 n_quarter dt */
    double tau_p;                /* barostat response time in use */
    /* dynamic state (with the system's: what a checkpoint must hold) */
    uint64_t cycle;        /* completed cycles */
    uint64_t k;            /* steps into the current cycle, 0 .. 4 n_quarter - 1 */
    double H, hdot;        /* cell height and its rate, set by the barostat */
    double hrate_integral; /* the barostat's integral term (a strain rate, 1/time) */
    /* measurements of the last force evaluation (derived from the state) */
    double gamma;                /* strain of the current state */
    double p_mobile, sxy_mobile; /* pressure and shear stress of the mobile disks */
    /* the pressure band (state too: a checkpoint holds it). band_cycle: the steps of the
     * current cycle, or of the last completed one until the next step starts a new one;
     * band_all: every step of the run; frame_*: P at the stroboscopic frames (cycle ends) */
    struct dem_shear_band band_cycle, band_all;
    double frame_p_min, frame_p_max, frame_p_sum;
    uint64_t n_frames, n_frames_within; /* frames, and those within DEM_SHEAR_FRAME_TOL of P */
    uint64_t n_cycles, n_cycles_within; /* cycles, and those within DEM_SHEAR_CYCLE_TOL of P */
};
/* The bands the model specification asks for (MODEL.md 5): +-10% at every step of a cycle,
 * +-3% at the stroboscopic frames. */
#define DEM_SHEAR_CYCLE_TOL 0.10
#define DEM_SHEAR_FRAME_TOL 0.03

/* Turns a packing (system initialised and filled, not set up; positions in its periodic
 * L x L box) into the shear cell: marks the boundary disks and moves the box to the
 * container. The caller then sets the system up (dem_system_setup_history) and calls
 * dem_shear_start(). */
int dem_shear_prepare(struct dem_shear *sh, struct dem_system *s, const struct dem_shear_params *p);
/* After set-up: measures the stress and sets the barostat rate for the first step. */
int dem_shear_start(struct dem_shear *sh, struct dem_system *s);
void dem_shear_release(struct dem_shear *sh);
/* One step of the protocol: drift, drive the boundary to the new strain and height, forces,
 * kick, barostat. Returns 1 when the step completed a cycle (the state is at gamma = 0),
 * 0 otherwise, negative on error. */
int dem_shear_step(struct dem_shear *sh, struct dem_system *s);
/* Strain after k steps into a cycle (exact: an integer times dgamma, 0 at k = 0, 2 n_q, 4 n_q) */
double dem_shear_gamma_at(const struct dem_shear *sh, uint64_t k);
/* Packing fraction of the cell: disk area / (L H). */
double dem_shear_phi(const struct dem_shear *sh);
/* Coordination of the mobile disks (contacts with boundary disks count). */
int dem_shear_coordination(const struct dem_shear *sh, const struct dem_system *s,
                           struct dem_coordination *out);

int dem_shear_escaped(const struct dem_shear *sh, const struct dem_system *s);
/* The band histograms of a cell whose state is filled in another way (a checkpoint): 0 or
 * DEM_ENOMEM. dem_shear_prepare() makes them; dem_shear_release() frees them. */
int dem_shear_alloc_bands(struct dem_shear *sh);

#endif
