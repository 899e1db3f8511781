/* dem_core.h - libdemq-core, the engine's physics: errors, the model's constants and contact
 * law, the system of disks (SoA arrays, periodic box, driven disks), the neighbour list with
 * its tangential history, the contact kernels, velocity Verlet, observables, random numbers
 * and a crude dense packing. No HDF5, no files, no protocol: the layers above (dem.h) build on
 * it. It never exits and never prints: errors come back as DEM_E* codes with a message on the
 * handle (dem_system.errmsg). Internals (list layout, allocator, order keys): core_internal.h.
 */
#ifndef DEM_CORE_H
#define DEM_CORE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define DEM_VERSION "0.4.0"

/* Error codes: 0 is success, every failure is negative. */
enum {
    DEM_OK = 0,
    DEM_ENOMEM = -1,   /* allocation failed */
    DEM_EINVAL = -2,   /* invalid parameter or state */
    DEM_EIO = -3,      /* a system call failed (errno is kept in the message) */
    DEM_EFORMAT = -4,  /* malformed input file */
    DEM_ENOINPUT = -5, /* an input file is missing or cannot be opened */
    DEM_EFAIL = -6,    /* the computation cannot go on (e.g. a disk left the shear cell) */
    DEM_ELOCKED = -7,  /* another process holds the resource (a job directory's lock) */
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
double dem_law_tcol(double kn, double restitution);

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

/* Verlet neighbour list (half list) with per-pair tangential history.
 * Row i holds the partners j > i whose distance was below r_i + r_j + skin when the list was
 * built, in ascending j. The rows are stored in slices of DEM_NL_W = 8 consecutive
 * particles (SELL layout): slice b holds rows 8b..8b+7 side by side, so that slot s of row i is
 * entry k = 8 (slice_first[b] + s) + (i mod 8); row i runs k = first[i], first[i] + DEM_NL_W, ...,
 * while k < last[i] (DEM_NL_ROW, core_internal.h). A slice is as long as its longest row; the
 * unused entries are padding (j = i, never touching). The contact kernels work a slice at a time,
 * one row per SIMD lane (contact.c). History (sx, sy, is_touching) is aligned with j[]. */
struct dem_neigh {
    double skin;
    size_t n_pairs;            /* pairs in the list (padding excluded) */
    size_t n_slots, cap_slots; /* entries, padding included: DEM_NL_W x sum of slice lengths */
    size_t *first, *last;      /* n: row i's first entry and its end (see above) */
    uint32_t *len;             /* n rounded up to DEM_NL_W: row lengths (0 past n) */
    size_t n_slices;           /* ceil(n / DEM_NL_W) */
    size_t *slice_first;       /* n_slices + 1: offsets in units of DEM_NL_W entries */
    uint32_t *j;               /* partner index */
    uint8_t *is_touching;      /* 1 while the pair overlaps */
    double *sx, *sy;           /* Cundall-Strack spring (tangential displacement) */
    /* the column of particle p: entries k with j[k] == p, in ascending row (built with the
     * list); the forces on p from partners below it are added through it */
    size_t *col_first; /* n + 1 offsets into col_k */
    uint32_t *col_k;
    /* per-entry results of the last force evaluation (scratch): the force of the pair on its
     * row particle and the torque on its partner; +0 where not touching */
    double *pf1, *pf2, *ptj;
    double *rec;     /* scratch: 8 doubles per particle (x y vx vy w r m driven) */
    double *vblk;    /* scratch: the virial partial sums, 64 doubles per block of slices (a block
                      * per 64 disks, DEM_NL_VBLOCK_DISKS), allocated with rec */
    double *x0, *y0; /* positions at the last build (displacement criterion) */
    struct dem_box box0; /* box at the last build: a changed box forces a rebuild */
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
/* Validates the state (dem_system_check_positions included; two disks at one position are
 * refused: no contact normal), derives masses and integration factors, wraps positions into
 * the box, builds the neighbour list and computes the initial forces without advancing the
 * tangential springs (as LAMMPS does in its setup). */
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
/* Image counters stay within +-DEM_IMAGE_MAX (LAMMPS data files' limit too), so that 2^30
 * box crossings of a run can never overflow them. */
#define DEM_IMAGE_MAX (INT32_MAX / 2)
/* What every configuration read from a file must satisfy before it is wrapped into the box: a
 * valid box, finite positions, and image counters that stay within +-DEM_IMAGE_MAX once each
 * disk is wrapped (a disk 10^300 box lengths away is refused: its place in the box is lost to
 * rounding and its counter would overflow). DEM_EINVAL with the message on s->errmsg. */
int dem_system_check_positions(struct dem_system *s);
/* What a state must satisfy to be written or reported (after any number of steps): every
 * position, velocity and spin finite, and no disk more than a box length outside the box
 * (one that moved further in one step). DEM_EFAIL with the first offender on s->errmsg. */
int dem_system_check_state(struct dem_system *s);
/* Affine rescaling of box and positions about the box origin by factor (> 0); velocities,
 * springs and counters are kept; the next force evaluation rebuilds the list. */
void dem_system_scale(struct dem_system *s, double factor);

/* Changes the time step of a set-up system (law.dt and the integration factors derived from it,
 * computed as dem_system_setup computes them). For relaxations that adapt their step (FIRE in
 * jamming); the state is otherwise untouched. */
void dem_system_set_dt(struct dem_system *s, double dt);

/* Reorders the particles (every per-particle array, ids included) in the engine's order:
 * bands of a quarter of a large diameter in y, bottom to top, cells of that width in x within
 * a band (core_internal.h). Before dem_system_setup() only. */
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
/* Seconds on the monotonic clock (the engine's one clock). */
double dem_clock_wall_s(void);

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
int dem_observe_rattler_min_contacts(double mu);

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

#endif
