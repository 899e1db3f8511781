/* dem.h - the one public header of libdemq-engine.
 *
 * A 2D discrete-element engine for bidisperse frictional disks: the linear spring-dashpot
 * contact with Cundall-Strack friction exactly as LAMMPS pair gran/hooke/history computes it,
 * velocity Verlet as fix nve/sphere disc, a periodic box, driven (boundary) disks, and an O(N)
 * neighbour list that keeps each contact's tangential history. It knows nothing of the daemon,
 * databases or sockets; it never exits and never prints: errors come back as DEM_E* codes with
 * a message on the handle (dem_system.errmsg).
 */
#ifndef DEM_H
#define DEM_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define DEM_VERSION "0.2.0"

/* Error codes: 0 is success, every failure is negative. */
enum {
    DEM_OK = 0,
    DEM_ENOMEM = -1,  /* allocation failed */
    DEM_EINVAL = -2,  /* invalid parameter or state */
    DEM_EIO = -3,     /* a system call failed (errno is kept in the message) */
    DEM_EFORMAT = -4, /* malformed input file */
};
const char *dem_strerror(int code);

/* ---- model constants (MODEL.md section 1) --------------------------------------------- */

#define DEM_PI 3.14159265358979323846 /* M_PI is not in strict C11 */
#define DEM_R_SMALL 1.0
#define DEM_R_LARGE 1.4
#define DEM_DT_FRACTION 0.012 /* dt = 0.012 t_col */

/* Collision time of two small disks, t_col = pi / sqrt(2 k_n / m_S - gamma^2 / 4), with the
 * damping chosen so that e = exp(-gamma t_col / 2) = e_n: closed form
 * t_col = sqrt((pi^2 + ln(e)^2) m_S / (2 k_n)). */
double dem_model_tcol(double kn, double restitution);

/* Parameters of the contact law. gamma_n and gamma_t are damping rates (1/time): the damping
 * force is m_eff * gamma * v, as in LAMMPS. */
struct dem_law {
    double kn, kt;           /* normal and tangential stiffness */
    double gamma_n, gamma_t; /* damping rates */
    double mu;               /* Coulomb friction coefficient */
    double dt;               /* time step */
};

/* The paper's model: k_n = 1, k_t = 2/7, e = 0.5, one gamma_n = gamma_t, dt = 0.012 t_col. */
void dem_law_paper(struct dem_law *law, double mu);
int dem_law_check(const struct dem_law *law);

/* ---- the system --------------------------------------------------------------------- */

/* A rectangular periodic box [xlo, xlo + lx) x [ylo, ylo + ly). */
struct dem_box {
    double xlo, ylo, lx, ly;
};

/* Hot per-particle loops are compiled three times, for x86-64 baseline, AVX2 (x86-64-v3) and
 * AVX-512 (x86-64-v4), and the loader picks the version this CPU runs. All do the same IEEE
 * operations (the engine is built without FMA contraction), so the results are the same bits. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__AVX512F__)
#define DEM_HOT_LOOP                                                                          \
    __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DEM_HOT_LOOP
#endif
/* The arrays of a loop do not overlap (GCC 12 does not vectorise some loops over several
 * restrict pointers without being told). */
#define DEM_IVDEP _Pragma("GCC ivdep")

/* Verlet neighbour list (half list) with per-pair tangential history.
 * Row i holds the partners j > i whose distance was below r_i + r_j + skin when the list was
 * built, in ascending j. The rows are stored in slices of DEM_NL_W consecutive particles
 * (SELL layout): slice b holds rows 8b..8b+7 side by side, so that slot s of row i is entry
 * k = 8 (slice_first[b] + s) + (i mod 8); row i runs k = first[i], first[i] + DEM_NL_W, ...,
 * while k < last[i] (use DEM_NL_ROW). A slice is as long as its longest row; the unused
 * entries are padding (j = i, never touching). The contact kernels work a slice at a time,
 * one row per SIMD lane (contact.c). History (sx, sy, is_touching) is aligned with j[]. */
#define DEM_NL_W 8
#define DEM_NL_VBLOCK_DISKS 64 /* disks per block of the virial's partial sums (contact.c) */
#define DEM_NL_ROW(nl, i, k) for (size_t k = (nl)->first[i]; k < (nl)->last[i]; k += DEM_NL_W)
struct dem_neigh {
    double skin;
    size_t n_pairs;             /* pairs in the list (padding excluded) */
    size_t n_slots, cap_slots;  /* entries, padding included: DEM_NL_W x sum of slice lengths */
    size_t *first, *last;       /* n: row i's first entry and its end (see above) */
    uint32_t *len;              /* n rounded up to DEM_NL_W: row lengths (0 past n) */
    size_t n_slices;            /* ceil(n / DEM_NL_W) */
    size_t *slice_first;        /* n_slices + 1: offsets in units of DEM_NL_W entries */
    uint32_t *j;                /* partner index */
    uint8_t *is_touching;       /* 1 while the pair overlaps */
    double *sx, *sy;            /* Cundall-Strack spring (tangential displacement) */
    /* the column of particle p: entries k with j[k] == p, in ascending row (built with the
     * list); the forces on p from partners below it are added through it */
    size_t *col_first;          /* n + 1 offsets into col_k */
    uint32_t *col_k;
    /* per-entry results of the last force evaluation (scratch): the force of the pair on its
     * row particle and the torque on its partner; +0 where not touching */
    double *pf1, *pf2, *ptj;
    double *rec;                /* scratch: 8 doubles per particle (x y vx vy w r m driven) */
    double *vblk; /* scratch: the virial partial sums, 64 doubles per block of slices (a block
                   * per 64 disks, DEM_NL_VBLOCK_DISKS), allocated with rec */
    double *x0, *y0;      /* positions at the last build (displacement criterion) */
    struct dem_box box0;  /* box at the last build: a changed box forces a rebuild */
    uint64_t n_builds;
    /* cell-list scratch */
    size_t n_cells, cap_cells;
    uint32_t *cell_head, *cell_next;
    uint32_t *scratch;
    size_t cap_scratch;
};

/* Particles in SoA arrays. The caller fills x, y, r (and optionally v, w, type, id,
 * is_driven) after dem_system_init(), then calls dem_system_setup(). Masses are the model's:
 * m = pi r^2 (areal density 1), disk inertia m r^2 / 2. Driven particles are not integrated:
 * whoever drives them sets x, y, vx, vy, w; they feel forces (recorded in fx, fy, tq) but do
 * not interact with each other. */
struct dem_system {
    size_t n;
    double *x, *y;    /* positions, wrapped into the box */
    double *vx, *vy;  /* velocities */
    double *w;        /* angular velocity (z) */
    double *fx, *fy;  /* force of the last evaluation (contacts + body force m g) */
    double *tq;       /* torque (z) of the last evaluation */
    double *r, *m;    /* radius, mass */
    double *dtfm;     /* derived: (dt/2) / m */
    double *dtir;     /* derived: ((dt/2) / (1/2)) / (r r m), the half-kick spin factor */
    double *dtv;      /* derived: dt (0 for driven particles: the drift leaves them) */
    int32_t *ix, *iy; /* periodic image counters */
    int64_t *id;      /* external identity (e.g. LAMMPS atom id) */
    int32_t *type;    /* external type (LAMMPS atom type) */
    uint8_t *is_driven;

    struct dem_box box;
    struct dem_law law;
    double gx, gy;  /* uniform body acceleration on mobile particles (0 by default) */
    double damping; /* background viscous damping rate (1/time) on mobile particles:
                     * F -= m damping v, tau -= I damping w; 0 by default, only the jamming
                     * relaxation uses it */
    struct dem_neigh nl;
    uint64_t step;
    double virial[4]; /* sum over contacts of F_a del_b of the last evaluation: xx, xy, yx, yy */
    double virial_driven[4]; /* the part of virial from pairs with one driven partner */
    /* With timing.on, dem_system_forces() adds the wall time of its two parts here (two clock
     * reads each, about 50 ns a step): the cost split that `demq-engine run` reports. */
    struct {
        int on;
        double neigh_s, forces_s;
    } timing;
    /* Threads of the particle loops and the force evaluation (OpenMP; 0 or 1: none), at most
     * one per 2500 disks (dem_system_threads). Every result is the same bits for any count
     * (par.h). Not part of the state. */
    int n_threads;
    int is_setup;
    char errmsg[512];
};

int dem_system_init(struct dem_system *s, size_t n);
void dem_system_release(struct dem_system *s);
/* Validates the state, derives masses and integration factors, wraps positions into the box,
 * builds the neighbour list and computes the initial forces without advancing the tangential
 * springs (as LAMMPS does in its setup). */
int dem_system_setup(struct dem_system *s, double skin);
/* Tangential history of touching pairs, keyed by particle pair: pair[2k], pair[2k+1] (i < j)
 * with spring (spring[2k], spring[2k+1]). What a packing or checkpoint file stores. */
struct dem_history {
    size_t n;
    uint32_t *pair;
    double *spring;
};
void dem_history_release(struct dem_history *h);
/* The touching pairs of the current list, in list order. */
int dem_history_collect(const struct dem_system *s, struct dem_history *h);
/* dem_system_setup() that first gives the listed pairs their springs (pairs that do not
 * overlap any more are dropped, as the force evaluation would). */
int dem_system_setup_history(struct dem_system *s, double skin, const struct dem_history *h);
/* A system exactly as a checkpoint saved it: like dem_system_setup_history(), but the forces,
 * torques and virials already in the arrays are kept (they were computed from the half-step
 * velocities and cannot be recomputed from the state) and no force is evaluated, so no spring
 * changes. Positions must already be wrapped into the box. */
int dem_system_restore(struct dem_system *s, double skin, const struct dem_history *h);
/* A deep copy of a set-up system (arrays, list, history, counters). dst must not be set up. */
int dem_system_clone(struct dem_system *dst, const struct dem_system *src);
/* Affine rescaling of box and positions about the box origin by factor (> 0); velocities,
 * springs and counters are kept; the next force evaluation rebuilds the list. */
void dem_system_scale(struct dem_system *s, double factor);

/* Morton (Z-order) key of cell (a, b): interleaved bits, 16 per coordinate (the order in which
 * jamming places its disks). */
uint32_t dem_system_morton(uint32_t a, uint32_t b);
/* The key of the engine's particle order: bands of height `band` in y, bottom to top, and
 * within a band cells of width `band` in x, left to right (16 bits each, clamped). With bands
 * of a quarter of a large diameter the half-list rows come out even: 3.2 list slots per disk
 * on jammed packings, against 3.75 along a Z-order curve (docs/performance.md). */
uint32_t dem_system_order_key(double x, double y, double xlo, double ylo, double band);
#define DEM_ORDER_BAND (0.5 * DEM_R_LARGE) /* a quarter of a large diameter */
/* Reorders the particles (every per-particle array, ids included) by dem_system_order_key()
 * with bands of DEM_ORDER_BAND. Before dem_system_setup() only. */
int dem_system_sort_spatial(struct dem_system *s);
/* The same order applied to a set-up system: every per-disk array (forces included) and every
 * spring follow their disks (a spring is negated where its pair's lower index changes), and the
 * list is rebuilt as dem_system_restore() does, without a force evaluation, so the state is the
 * same. Later sums run in another order, so the motion continues to round-off, not bit for
 * bit: for protocols that are not restarted from checkpoints (jamming). */
int dem_system_reorder(struct dem_system *s);
/* The threads s's loops use: n_threads, capped at one per 2500 disks. */
int dem_system_threads(const struct dem_system *s);

/* One velocity-Verlet step; dem_system_run() does n of them. They fail (DEM_ENOMEM) only when
 * the neighbour list cannot grow, and the system cannot go on after that. */
int dem_system_step(struct dem_system *s);
int dem_system_run(struct dem_system *s, uint64_t n_steps);

/* The parts of a step, for protocols that drive particles between them:
 * first half kick + drift + wrap; then neighbour check and forces; then second half kick. */
void dem_integrate_first(struct dem_system *s);
void dem_integrate_second(struct dem_system *s);
/* dem_integrate_second, then dem_integrate_first of the next step, in one pass (the same
 * operations); returns 1 if some particle has now moved more than skin / 2 since the last
 * list build (the check of dem_neigh_update, for dem_neigh_update_moved). */
int dem_integrate_second_first(struct dem_system *s);
int dem_system_forces(struct dem_system *s, int update_history);

/* ---- neighbour list ------------------------------------------------------------------ */

/* Rebuilds the list from the current positions, carrying every touching pair's history over. */
int dem_neigh_build(struct dem_system *s);
/* Rebuilds when some particle moved more than skin / 2 since the last build. */
int dem_neigh_update(struct dem_system *s);
/* The same when that check is already made (moved: its outcome, dem_integrate_second_first). */
int dem_neigh_update_moved(struct dem_system *s, int moved);
void dem_neigh_release(struct dem_neigh *nl);
/* 64-byte aligned memory (free() releases it), rounded up to whole 64-byte lines: the arrays
 * the AVX-512 kernel loads whole vectors from. */
void *dem_alloc64(size_t bytes);
/* Seconds on the monotonic clock (the engine's one clock). */
double dem_wall_s(void);

/* ---- forces ------------------------------------------------------------------------- */

/* Clears and recomputes fx, fy, tq (and virial) from the current state. With update_history
 * the tangential springs advance by one time step; without it they are only read.
 * Three kernels compute it, with the same IEEE operations in the same order and so the same
 * bits: a portable scalar one, an AVX2 one (four rows per vector) and an AVX-512 one (eight),
 * chosen at run time from the CPU; the environment variable DEMQ_KERNEL (scalar, avx2,
 * avx512) asks for one. */
void dem_contact_forces(struct dem_system *s, int update_history);
enum dem_kernel { DEM_KERNEL_AUTO, DEM_KERNEL_SCALAR, DEM_KERNEL_AVX2, DEM_KERNEL_AVX512 };
/* Selects the kernel for the whole process and returns the one in use: AUTO is DEMQ_KERNEL's
 * if this CPU runs it, else the fastest this CPU runs; a kernel this CPU (or build) cannot run
 * gives AUTO's choice. */
enum dem_kernel dem_contact_kernel_select(enum dem_kernel k);
/* 1 if this CPU runs kernel k (and it was built in). */
int dem_contact_kernel_available(enum dem_kernel k);
/* "scalar", "avx2" or "avx512": the kernel in use. */
const char *dem_contact_kernel_name(void);
/* The kernel of a name (as above), or DEM_KERNEL_AUTO for "auto"; -1 if unknown. */
int dem_contact_kernel_parse(const char *name);

/* Minimum-image separation in the periodic box (the one rule used by every module). */
static inline void dem_box_min_image(const struct dem_box *b, double *dx, double *dy)
{
    if (*dx > 0.5 * b->lx)
        *dx -= b->lx;
    else if (*dx < -0.5 * b->lx)
        *dx += b->lx;
    if (*dy > 0.5 * b->ly)
        *dy -= b->ly;
    else if (*dy < -0.5 * b->ly)
        *dy += b->ly;
}

/* ---- observables --------------------------------------------------------------------- */

double dem_observe_kinetic(const struct dem_system *s); /* translational + rotational */
size_t dem_observe_n_contacts(const struct dem_system *s);
/* Love-Weber stress (contact part of the last force evaluation plus the kinetic term, over the
 * box area): out[0..3] = xx, xy, yx, yy. */
void dem_observe_stress(const struct dem_system *s, double out[4]);
double dem_observe_pressure(const struct dem_system *s);
double dem_observe_packing_fraction(const struct dem_system *s);

/* Coordination without rattlers: disks with fewer than min_contacts contacts are removed,
 * repeatedly, until none is left (min_contacts = 2 for mu > 0, 3 for mu = 0, MODEL.md 4);
 * z = 2 n_contacts_kept / n_kept (0 if nothing is kept). */
struct dem_coordination {
    size_t n_contacts;      /* all touching pairs */
    size_t n_kept;          /* non-rattlers */
    size_t n_contacts_kept; /* contacts between non-rattlers */
    double z;
    double rattler_fraction;
};
int dem_observe_coordination(const struct dem_system *s, int min_contacts,
                             struct dem_coordination *out);
/* The same where disks with fixed[i] != 0 (e.g. the driven boundary) are never removed and
 * not counted: z = (contact ends on kept counted disks) / (kept counted disks), so a contact
 * with a fixed disk counts once; n_contacts_kept counts the contacts with at least one
 * counted end; rattler_fraction is over counted disks. fixed = NULL is the plain rule. */
int dem_observe_coordination_fixed(const struct dem_system *s, int min_contacts,
                                   const uint8_t *fixed, struct dem_coordination *out);
/* The rattler rule of MODEL.md section 4 for friction mu. */
int dem_rattler_min_contacts(double mu);

/* ---- random numbers (xoshiro256**, seeded by splitmix64) ----------------------------- */

struct dem_rng {
    uint64_t s[4];
};
void dem_rng_seed(struct dem_rng *g, uint64_t seed);
uint64_t dem_rng_next(struct dem_rng *g);
double dem_rng_uniform(struct dem_rng *g); /* [0, 1) with 53 random bits */

/* ---- packings ------------------------------------------------------------------------ */

/* A dense bidisperse packing for benchmarks: n disks (half small, half large) placed at random
 * at packing fraction phi, then relaxed by damped DEM steps. Crude; the jamming protocol is the
 * physical one. On success *s is initialised and set up with the given law. */
int dem_pack_dense(struct dem_system *s, size_t n, double phi, uint64_t seed,
                   const struct dem_law *law, double skin);

/* ---- jammed packings: quasi-static isotropic compression (MODEL.md section 4) -------- */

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
    double damping;           /* background damping rate during relaxation (see jam.c) */
    double force_tol;         /* relaxed: max |F_i| and |tau_i| / R_S below force_tol x f_mean */
    double final_force_tol;   /* the same, for the packing that is returned */
    double ke_tol;            /* relaxed: kinetic energy per disk below ke_tol x f_mean^2 / kn */
    double pressure_zero;     /* relaxed and unjammed: contact pressure below this x target */
    uint64_t max_relax_steps; /* per relaxation; beyond it the jam fails */
    double phi_max;           /* give up above this packing fraction (unreachable target) */
    double skin;
    int threads;              /* threads of the DEM steps (dem_system.n_threads): same result */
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
 * the touching pairs kept, background damping off). */
int dem_jam(const struct dem_jam_params *p, struct dem_system *s, struct dem_jam_result *r);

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
    double barostat_time; /* response time tau_p of the barostat; 0: sqrt(t_acoustic t_cycle) */
};
void dem_shear_defaults(struct dem_shear_params *p);
int dem_shear_check(const struct dem_shear_params *p, char *errmsg, size_t size);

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
};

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

/* ---- trajectories: H5MD 1.1 segment files (traj.c; layout in schema/trajectory.md) ----- */

/* The scalars recorded with each frame. */
struct dem_frame {
    uint64_t step, cycle;
    double time, gamma, L, H;
    double phi, pressure, pressure_mean, sigma_xy, z, rattler_fraction, dx2;
};

/* Frames are kept in memory and written out as whole, never-reopened segment files of
 * per_segment frames: DIR/PREFIX-FFFFFF.h5, FFFFFF the index of its first frame (or, with
 * per_segment = 0, one file DIR/PREFIX.h5 on dem_traj_flush). A segment is written to a
 * temporary name, fsync'ed and renamed, so a file with a final name is always complete. */
struct dem_traj {
    char dir[2048], prefix[64];
    size_t n, per_segment;
    double *radius;
    int64_t *id;
    uint8_t *boundary;
    size_t n_params;
    const char *const *param_names; /* the run's parameters, written as attributes */
    const double *param_values;
    uint64_t n_committed; /* frames in segment files */
    size_t n_pending, cap;
    double *pos; /* pending positions, n_pending x n x 2 */
    struct dem_frame *frames;
    char errmsg[512];
};
int dem_traj_open(struct dem_traj *t, const char *dir, const char *prefix,
                  const struct dem_system *s, size_t per_segment);
/* Adds a frame of s (positions unwrapped); writes a segment when per_segment are pending. */
int dem_traj_add(struct dem_traj *t, const struct dem_system *s, const struct dem_frame *f);
/* Replaces the pending frames by m given ones (positions m x n x 2): what a checkpoint saved. */
int dem_traj_set_pending(struct dem_traj *t, const double *pos, const struct dem_frame *frames,
                         size_t m);
/* Writes the pending frames as a segment (nothing if none are pending). */
int dem_traj_flush(struct dem_traj *t);
void dem_traj_release(struct dem_traj *t);

/* Reading a trajectory back (trajread.c), one frame at a time: a series of segment files
 * DIR/PREFIX-DIGITS.h5 in name order (files ending in .tmp, unfinished writes, are ignored) or
 * one file. Opening checks every file (format, the same disks, contiguous frames); a frame is
 * then read on demand, one segment open at a time. */
#define DEM_TRAJ_N_PARAMS 17
/* The /parameters attributes of schema/trajectory.md, in this order in param[] (NaN if absent) */
extern const char *const dem_traj_param_names[DEM_TRAJ_N_PARAMS];
enum {
    DEM_TRAJ_MU,
    DEM_TRAJ_GAMMA,
    DEM_TRAJ_SEED,
    DEM_TRAJ_N,
    DEM_TRAJ_PRESSURE,
    DEM_TRAJ_INERTIAL,
    DEM_TRAJ_CYCLES,
    DEM_TRAJ_L,
    DEM_TRAJ_H0,
    DEM_TRAJ_DT,
    DEM_TRAJ_N_QUARTER,
    DEM_TRAJ_DGAMMA,
    DEM_TRAJ_BAROSTAT,
    DEM_TRAJ_LAYER,
    DEM_TRAJ_N_BOUNDARY,
    DEM_TRAJ_XC,
    DEM_TRAJ_YC
};

struct h5u;
struct dem_trajread_seg;
struct dem_trajread {
    size_t n;          /* disks */
    double *radius;    /* n */
    uint8_t *boundary; /* n: 1 for driven boundary disks */
    double param[DEM_TRAJ_N_PARAMS];
    uint64_t n_frames; /* in the whole series */
    int is_missing;    /* the open failed because there is no such directory or file */
    /* private */
    char dir[2048], path[2200];
    size_t n_segs, cur;
    struct dem_trajread_seg *segs;
    struct h5u *h5;           /* the open segment */
    struct dem_frame *frames; /* its scalars */
    size_t cap_frames;
    char errmsg[512];
};
int dem_trajread_open(struct dem_trajread *r, const char *dir, const char *prefix);
int dem_trajread_open_file(struct dem_trajread *r, const char *path);
/* Frame t (0 .. n_frames - 1): positions into pos (n x 2, may be NULL), scalars into f (may
 * be NULL). Sequential access reads each segment's scalars once. */
int dem_trajread_frame(struct dem_trajread *r, uint64_t t, double *pos, struct dem_frame *f);
void dem_trajread_close(struct dem_trajread *r);

/* ---- packing files (HDF5; layout in schema/packing.md) ------------------------------- */

struct dem_packing_info {
    int has_jam; /* made by dem_jam: jam and result describe how */
    struct dem_jam_params jam;
    struct dem_jam_result result;
    struct dem_law law; /* the law the state was made or last integrated with */
};
/* Writes the state (particles, box, touching pairs with their springs), its observables and
 * info atomically. */
int dem_packing_write(struct dem_system *s, const char *path, const struct dem_packing_info *info);
/* Reads a packing into an initialised-by-this-call system (not set up) and its contact history
 * (release it with dem_history_release); info may be NULL. */
int dem_packing_read(struct dem_system *s, const char *path, struct dem_history *h,
                     struct dem_packing_info *info);
/* 1 if the file starts with the HDF5 signature, 0 if not, negative if it cannot be read. */
int dem_file_is_hdf5(const char *path);

/* ---- LAMMPS data files (atom_style sphere, 2D) -------------------------------------- */

/* Reads a LAMMPS data file into an initialised-by-this-call system (positions, radii from the
 * diameter column, velocities and spins from an optional Velocities section, image flags,
 * ids and types). Masses come from the model, whatever the density column says. Errors name
 * the file and line. */
int dem_lammps_read(struct dem_system *s, const char *path);
/* Writes the state as a data file LAMMPS reads back, atomically (tmp, fsync, rename). */
int dem_lammps_write(struct dem_system *s, const char *path);

/* ---- files --------------------------------------------------------------------------- */

/* Write-new-then-rename: fsync the file, rename over path, fsync the directory. */
int dem_file_commit(FILE *tmp_fp, const char *tmp_path, const char *path, char *errmsg,
                    size_t errmsg_size);
/* The same for a file already written and closed by another library (HDF5). */
int dem_file_commit_path(const char *tmp_path, const char *path, char *errmsg, size_t size);

/* ---- analysis (voronoi.c, d2min.c, stats.c, vanhove.c, cluster.c, analyze.c, sweep.c) --- */

/* The analysis part of libdemq-engine (MODEL.md section 6): pure functions on
 * arrays of positions, radii and displacements. Like the rest of the engine they never print
 * and never exit: they return 0 or a negative DEM_E* code (dem.h).
 *
 * Radical (Laguerre) Voronoi tessellation (voronoi.c). The cell of disk i is the set of points
 * p whose power distance |p - x_i|^2 - R_i^2 is the smallest over all disks (and, in a periodic
 * box, all their images). For two disk sizes this is the correct generalisation of the Voronoi
 * cell: the boundary between two touching disks passes through their contact point, and the
 * cells tile the plane. The local packing fraction is phi_i = pi R_i^2 / V_i.
 */
/* Area reported for a cell that is not bounded (non-periodic tessellation only: the disks on
 * the hull of the set, e.g. the outer boundary layer of the shear cell). */
#define DEM_VORONOI_UNBOUNDED (-1.0)

struct dem_voronoi_cand;

/* A tessellation workspace (caller-owned: dem_voronoi_init / dem_voronoi_release). It keeps
 * a copy of the positions (wrapped into the box when periodic) and a cell list; after
 * dem_voronoi_cell() the polygon of that one cell is in vx, vy (absolute coordinates, around
 * the disk's wrapped centre, counter-clockwise) with nbr[k] the disk whose half-plane bounds
 * the edge from vertex k to vertex k + 1 (-1: the edge is on the construction square, i.e. the
 * cell is unbounded). */
struct dem_voronoi {
    size_t n;
    int is_periodic;
    struct dem_box box;    /* periodic: the box; otherwise the bounding box of the centres */
    double *x, *y, *r;     /* copies, wrapped into the box when periodic */
    double r_max, spacing; /* largest radius, mean spacing sqrt(area / n) */
    /* cell list */
    size_t ncx, ncy;
    double hx, hy;
    size_t *cell_first; /* ncx * ncy + 1 offsets into cell_item */
    size_t *cell_item;
    /* candidate neighbours of the current cell (offset from the centre, index; voronoi.c) */
    size_t n_cand, cap_cand;
    struct dem_voronoi_cand *cand;
    /* the current cell polygon */
    size_t nv, cap_v;
    double *vx, *vy;
    long *nbr;
    double *sx, *sy; /* the clipping buffer (cap_v) */
    long *snbr;
    double rc_used; /* the cutoff that made the last cell certain */
};

/* Sets up the workspace for n disks at (x, y) with radii r. is_periodic: box is periodic in x
 * and y (box->lx, ly > 0 required); otherwise box is ignored (may be NULL) and the disks on
 * the hull get unbounded cells. Radii must be >= 0. DEM_EINVAL on bad input, DEM_ENOMEM. */
int dem_voronoi_init(struct dem_voronoi *v, size_t n, const double *x, const double *y,
                     const double *r, const struct dem_box *box, int is_periodic);
void dem_voronoi_release(struct dem_voronoi *v);

/* Computes the cell of disk i into v->vx, vy, nbr, nv and its area into *area
 * (DEM_VORONOI_UNBOUNDED for an unbounded cell; 0 for an empty cell, possible only for
 * strongly overlapping disks). The neighbour search starts at a cutoff of
 * 2 r_max + 3 spacings and doubles until no disk beyond the cutoff can cut the cell. */
int dem_voronoi_cell(struct dem_voronoi *v, size_t i, double *area);

/* All cell areas (area[n]) in one call: init, every cell, release. */
int dem_voronoi_areas(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, int is_periodic, double *area);

/* phi_i = pi r_i^2 / area_i; -1 where the cell is unbounded or empty. */
void dem_voronoi_local_phi(size_t n, const double *r, const double *area, double *phi);

/* ---- non-affine motion over a cycle (d2min.c) ---------------------------------------- */

/* Contact-based D2min, the paper's definition (MODEL.md section 6):
 *     d_i = dr_i - sum_{j in contacts(i)} dr_j / N_i,   D2min = < |d_i|^2 >,
 * with the displacement taken relative to the imposed affine deformation of the cell,
 *     dr_i = x_i - F x0_i,
 * F the 2 x 2 deformation gradient from the reference frame (gamma = 0 at the start of the
 * cycle) to the current one, row-major {Fxx, Fxy, Fyx, Fyy}; for the shear cell
 * F = {1, gamma H/H0, 0, H/H0}; NULL means the identity. Without removing F, a homogeneous
 * deformation E would leave d_i = E (x0_i - mean of x0_j) != 0 wherever a disk is off the
 * centroid of its contacts; with it, any translation plus the cell's own affine deformation
 * gives d_i = 0 (VERIFICATION A5). The origin of the coordinates does not matter: it shifts
 * every dr_i by the same vector, which the neighbour mean removes.
 * Contacts: n_pairs pairs (pi[k], pj[k]) of the reference frame, each listed once. Positions
 * are unwrapped (continuous in time). d2[i] = |d_i|^2, or -1 for a disk without contacts;
 * *mean averages d2 over the disks with is_included[i] (NULL: all) and N_i > 0, *n_used their
 * number. DEM_EINVAL on a bad index or when no disk qualifies. */
int dem_d2min_contact(size_t n, const double *x0, const double *y0, const double *x,
                      const double *y, const double F[4], size_t n_pairs, const uint32_t *pi,
                      const uint32_t *pj, const uint8_t *is_included, double *d2, double *mean,
                      size_t *n_used);

/* Falk-Langer D2min over the same contacts, the local best affine fit:
 *     D2min_i = min_E sum_j |(dr_j - dr_i) - E (x0_j - x0_i)|^2 / N_i,
 * zero for any affine field, whatever its gradient. x0_j - x0_i is taken in the minimum image
 * of box when box is not NULL. d2[i] = -1 where the fit is undetermined (N_i < 2 or collinear
 * contacts); mean and n_used as above. */
int dem_d2min_falk_langer(size_t n, const double *x0, const double *y0, const double *x,
                          const double *y, const struct dem_box *box, size_t n_pairs,
                          const uint32_t *pi, const uint32_t *pj, const uint8_t *is_included,
                          double *d2, double *mean, size_t *n_used);

/* ---- statistics of one-cycle displacements (stats.c) --------------------------------- */

/* Memory function M = - < dx_i(t_w - 1, 1) . dx_i(t_w, 1) > / < |dx_i(t_w, 1)|^2 > over the
 * disks with is_included[i] (NULL: all): (dxp, dyp) the previous cycle's displacements,
 * (dx, dy) this cycle's. M = 1 for exact back-and-forth motion (the paper's sign), 0 for
 * uncorrelated steps. DEM_EINVAL if no disk or no motion. */
int dem_stats_memory(size_t n, const double *dxp, const double *dyp, const double *dx,
                     const double *dy, const uint8_t *is_included, double *m);

/* 2D non-Gaussian parameter alpha_2 = <r^4> / (2 <r^2>^2) - 1 of displacements (dx, dy):
 * 0 for a Gaussian, -1/2 for steps of one fixed length. DEM_EINVAL if no disk or no motion. */
int dem_stats_alpha2(size_t n, const double *dx, const double *dy, const uint8_t *is_included,
                     double *alpha2);

/* Centred running mean of width w over a series: out[t] = mean of in[t - w/2 .. t + w - 1 - w/2]
 * (integer division: width 15 is t - 7 .. t + 7, width 50 is t - 25 .. t + 24); NaN where the
 * window does not fit in 0 .. n - 1 or holds a NaN. in and out must not overlap. */
int dem_stats_running_mean(size_t n, const double *in, size_t width, double *out);

/* ---- self Van Hove function (vanhove.c) ---------------------------------------------- */

/* A histogram of |d_i| / scale over many frames: bin k is [k width, (k + 1) width); values
 * beyond the last bin are counted in n_over. The density G_s = count / (n_total width)
 * integrates to 1 - n_over / n_total. */
struct dem_vanhove {
    size_t n_bins;
    double width;
    double *count;  /* n_bins */
    double n_total; /* every value added */
    double n_over;  /* values >= n_bins width */
};
int dem_vanhove_init(struct dem_vanhove *g, size_t n_bins, double width);
void dem_vanhove_release(struct dem_vanhove *g);
/* Adds |d[i]| / scale for the disks with is_included[i] (NULL: all). */
int dem_vanhove_add(struct dem_vanhove *g, size_t n, const double *d, double scale,
                    const uint8_t *is_included);
int dem_vanhove_density(const struct dem_vanhove *g, double *density);
/* Fit of the tail G_s ~ A exp(-d / xi): weighted least squares of ln G_s against the bin centre
 * (weights: the counts) over the bins from the first whose centre is >= d_min up to the last
 * of the contiguous run with count >= min_count. d_lo, d_hi: the range used; xi_err: the
 * standard error of the fit. DEM_EINVAL (xi NaN) with fewer than 3 bins or no decay. */
struct dem_vanhove_fit {
    double xi, xi_err, log_amplitude;
    double d_lo, d_hi;
    size_t n_bins_used;
};
int dem_vanhove_tail_fit(const struct dem_vanhove *g, double d_min, double min_count,
                         struct dem_vanhove_fit *fit);

/* ---- contacts and clusters (cluster.c) ----------------------------------------------- */

/* A list of pairs (i[k], j[k]), i < j. */
struct dem_pairs {
    size_t n, cap;
    uint32_t *i, *j;
};
void dem_pairs_release(struct dem_pairs *p);
/* Every pair of disks in contact, r_ij < R_i + R_j, from positions and radii (open geometry,
 * no periodic images), by binning; out is initialised here. DEM_EINVAL for non-finite input or
 * a set so sparse its bounding box would need more than about 4 bins per disk. */
int dem_cluster_contacts(size_t n, const double *x, const double *y, const double *r,
                         struct dem_pairs *out);
/* Labels the round(fraction m) (at least 1) disks with the largest finite value among the m
 * included ones (ties: lower index first); *n_labelled their number. */
int dem_cluster_top(size_t n, const double *value, const uint8_t *is_included, double fraction,
                    uint8_t *is_labelled, size_t *n_labelled);
/* Clustering level: the size of the largest connected component of the labelled disks, two
 * labelled disks being connected when in contact (r_ij < R_i + R_j; minimum image of box when
 * box is not NULL), divided by the number labelled; *largest (may be NULL) the size. O(m^2)
 * in the m labelled disks. DEM_EINVAL if none is labelled. */
int dem_cluster_level(size_t n, const double *x, const double *y, const double *r,
                      const struct dem_box *box, const uint8_t *is_labelled, double *level,
                      size_t *largest);

/* ---- the analysis of one job's trajectory (analyze.c; schema/analysis.md) ------------- */

/* Settings; dem_analysis_defaults() gives the documented ones (docs/analysis.md). */
struct dem_analysis_opts {
    uint64_t t_f;             /* filter of the coarse-grained displacement (15) */
    double top_fraction;      /* labelled fraction for the clustering level (0.05) */
    uint64_t cluster_window;  /* Dt: windows [k Dt, (k + 1) Dt) (100 cycles) */
    uint64_t msd_every;       /* MSD origins every this many cycles, plus log-spaced (100) */
    uint64_t voronoi_every;   /* Voronoi frames every this many cycles, plus the last (100) */
    double transient;         /* cycles with t_w Gamma < transient are the transient (20) */
    double gs_width;          /* G_s bin width in d_x (0.1) ... */
    size_t gs_bins;           /* ... and bins (200: d_x < 20) */
    size_t map_bins;          /* bins along x of the spatio-temporal map (40) */
    double phi_lo, phi_width; /* histogram of phi_i: bins from phi_lo of phi_width (0.5, ... */
    size_t phi_bins;          /* ... 0.005, 120: up to 1.1), plus under- and overflow */
};
void dem_analysis_defaults(struct dem_analysis_opts *o);

/* D2min over one high-resolution cycle. */
struct dem_analysis_hires {
    uint64_t cycle;
    size_t n_frames, n_contacts;
    double *gamma, *d2min, *d2min_fl;
};

/* The streaming analysis: init, dem_analysis_frame() for frames 0, 1, ... in order,
 * dem_analysis_hires() for each high-resolution file, dem_analysis_finish(), then the writers.
 * Per-cycle series have n_frames entries, NaN where a definition needs frames that are not
 * there (dx2 of the last frame, M of frames 0 and the last, the coarse-grained quantities of
 * the first t_f - 1 and the last t_f frames, smoothed values whose window does not fit). */
struct dem_analysis {
    struct dem_analysis_opts o;
    size_t n, n_mobile;
    uint64_t n_frames, n_seen;
    double gamma_amp, L, xc;
    double *radius;
    uint8_t *is_mobile;
    /* per cycle t_w */
    double *phi, *dx2, *m, *m_xy, *alpha2, *p_dx_gt3, *dr2_cg, *cluster, *z, *pressure;
    double *dx2_s15, *dx2_s50, *m_s15, *m_s50, *m_fig2d; /* after finish */
    double *map;                                         /* n_frames x map_bins */
    /* G_s of cycles after the transient, and its tail fit */
    struct dem_vanhove gs;
    uint64_t gs_cycles, gs_first, gs_last;
    struct dem_vanhove_fit fit;
    int has_fit;
    /* MSD */
    size_t n_origins, n_lags;
    uint64_t *origin, *lag;
    int32_t *lag_index, *origin_slot; /* per frame: index in lag[] / origin[], or -1 */
    double *origin_pos;               /* n_origins x n_mobile x 2 */
    double *msd;                      /* n_origins x n_lags, NaN where origin + lag > last */
    double *msd_stationary;           /* n_lags: mean over origins after the transient */
    uint64_t *msd_n_stationary;
    /* clustering windows */
    size_t n_windows;
    uint64_t *win_start, *win_cycles;
    double *win_level, cluster_late;
    /* Voronoi */
    size_t n_vor;
    uint64_t *vor_frame, vor_unbounded;
    double *vor_mean, *vor_global, *vor_hist; /* vor_hist: n_vor x (phi_bins + 2) */
    /* D2min */
    size_t n_hires;
    struct dem_analysis_hires *hires;
    /* scratch: ring of the last frames, displacements, labels */
    size_t ring_len;
    double *ring, *dx, *dy, *dxp, *dyp, *zero, *cgx, *cgy, *cg2, *px, *py;
    uint8_t *label;
    char errmsg[512];
};
int dem_analysis_init(struct dem_analysis *a, const struct dem_analysis_opts *o, size_t n,
                      const double *radius, const uint8_t *boundary, uint64_t n_frames,
                      double gamma_amp, double L, double xc);
/* Frame t (positions n x 2 as in the file, f its scalars). */
int dem_analysis_frame(struct dem_analysis *a, uint64_t t, const double *pos,
                       const struct dem_frame *f);
/* One high-resolution cycle (r: its file, opened with dem_trajread_open_file). */
int dem_analysis_hires(struct dem_analysis *a, struct dem_trajread *r, uint64_t cycle);
int dem_analysis_finish(struct dem_analysis *a);
/* analysis.h5 (param: the trajectory's DEM_TRAJ_N_PARAMS parameters) and the per-cycle CSV,
 * each written as PATH.tmp, fsync'ed and renamed. */
int dem_analysis_write(struct dem_analysis *a, const char *path, const double *param,
                       int is_complete);
int dem_analysis_write_csv(struct dem_analysis *a, const char *path);
void dem_analysis_release(struct dem_analysis *a);

/* ---- the sweep level: phi_f and the state diagram (sweep.c; docs/analysis.md) --------- */

/* The rules (dem_sweep_rules_defaults gives the documented values). */
struct dem_sweep_rules {
    double stationary_drift;      /* |drift of phi over the last half| below this (1e-3) */
    double xi_crossover;          /* the G_s tail's xi at Gamma_C (1.58, the paper's) */
    double caged_ratio;           /* caged: MSD(lag_long) / MSD(lag_short) below this (2) ... */
    uint64_t lag_short, lag_long; /* ... of the time-averaged MSD (lags 10 and 100) */
};
void dem_sweep_rules_defaults(struct dem_sweep_rules *r);

/* phi_f = mean of phi over the last ceil(n / 10) frames; drift = least-squares slope of phi
 * against t_w over the last half (frames n/2 .. n - 1) times the cycles it spans (NaN with
 * fewer than 3 frames there). */
int dem_sweep_phi_final(size_t n, const double *phi, double *phi_f, double *drift);
/* The first k >= from where y goes from above level to at most level between x[k] and
 * x[k + 1] (non-finite values skipped), interpolated linearly in x; DEM_EINVAL and NaN if
 * there is none. */
int dem_sweep_crossing(size_t n, const double *x, const double *y, double level, size_t from,
                       double *x_cross);

/* What the sweep needs of one job's analysis.h5. */
struct dem_sweep_job {
    double mu, gamma, seed;
    uint64_t n_frames;
    double phi_0, phi_f, phi_drift, cluster_late, dx2_late;
    size_t gs_bins;
    double gs_width, gs_total, gs_over, *gs_count;
    size_t n_lags;
    uint64_t *lag;
    double *msd; /* time-averaged MSD after the transient, per lag */
};
int dem_sweep_read_job(const char *path, struct dem_sweep_job *j, char *errmsg, size_t size);
void dem_sweep_job_release(struct dem_sweep_job *j);

/* One (mu, Gamma) point, its seeds pooled: means of phi_0, phi_f, drift, clustering level,
 * dx2; stationary if every seed is; G_s counts summed and the tail refitted (xi); the MSD at
 * the two lags averaged over seeds, msd_ratio = long / short. */
struct dem_sweep_point {
    double mu, gamma;
    size_t n_jobs;
    double phi_0, phi_f, phi_drift, cluster_late, dx2_late;
    int is_stationary;
    double xi, xi_err, gs_total;
    double msd_short, msd_long, msd_ratio;
};
int dem_sweep_pool(size_t n, const struct dem_sweep_job *const *jobs,
                   const struct dem_sweep_rules *r, struct dem_sweep_point *p);

/* The state diagram at one mu, from its points in ascending Gamma:
 * gamma_opt  the Gamma of the largest phi_f (is_opt_at_edge: the first or last Gamma, i.e. no
 *            interior maximum was seen);
 * gamma_nc   the first Gamma above gamma_opt where phi_f - phi_0 falls to <= 0, interpolated
 *            (phi_0: mean over the points);
 * gamma_c    the first Gamma where xi falls from above xi_crossover to at most it, interpolated;
 * gamma_ela  the largest Gamma such that it and every smaller one are caged (msd_ratio below
 *            caged_ratio); NaN when the smallest is not. */
struct dem_sweep_state {
    double mu, phi_0, gamma_opt, gamma_nc, gamma_c, gamma_ela;
    int is_opt_at_edge;
};
int dem_sweep_state(size_t n, const struct dem_sweep_point *p, const struct dem_sweep_rules *r,
                    struct dem_sweep_state *s);
/* sweep.h5 (points, state per mu, rules, the job directories) and sweep.csv (a row per point
 * with its mu's state), each written as PATH.tmp, fsync'ed and renamed. */
int dem_sweep_write(const char *path, const struct dem_sweep_point *p, size_t n_points,
                    const struct dem_sweep_state *s, size_t n_states,
                    const struct dem_sweep_rules *r, const char *const *job_dirs, size_t n_jobs,
                    char *errmsg, size_t size);
int dem_sweep_write_csv(const char *path, const struct dem_sweep_point *p, size_t n_points,
                        const struct dem_sweep_state *s, size_t n_states, char *errmsg,
                        size_t size);

#endif
