/* dem.h - 2D discrete elements for coaldiff, header-only C99.

   WHAT IS HERE
   2D discrete elements: rigid disks joined by breakable bonds, frictional
   contacts between touching unbonded disks and between disks and rigid
   straight walls, a neighbour grid with a Verlet skin, a velocity Verlet
   integrator with local and viscous damping, and packing builders (the
   regular hexagonal packing below, and a random dense packing of polydisperse
   disks, dem_random_pack, described at its definition). Not here: periodic
   boundaries, disk-segment (finite) walls, a 3D version.

   UNITS
   SI throughout. A disk is a cylinder of unit thickness (1 m) seen end-on:
   mass kg, force N, torque N m, stiffness N/m, stress Pa on a section of the
   given width and unit thickness. A uniform disk has I = m r^2 / 2
   (dem_disk_inertia).

   DISKS (dem_particles, struct-of-arrays views on the caller's arrays)
   x, y, vx, vy, theta, omega, force and torque accumulators fx, fy, torque,
   radius, mass, inertia, optional external forces and torques (fx_ext,
   fy_ext, torque_ext: a host's fluid drag, held over the step) and a flag: DEM_FREE disks move under their forces;
   DEM_FIXED disks move at their own (vx, vy, omega), which forces never change
   (zero: held in place; else a prescribed boundary row).

   BONDS (dem_bonds): a rotational bond in the manner of Esys-Particle's
   (Wang et al. 2006: normal, shear and bending springs), in 2D, written here
   in a total, potential form of our own. Chosen over Potyondy and Cundall's
   parallel bond because its three springs are given directly as spring
   constants (kn, ks, kb), so the lattice's elastic constants follow from them
   in closed form (below), and because in total (not incremental) form it
   derives from a potential: bonded motion without damping conserves energy
   (no drift, only velocity Verlet's bounded O(dt^2) oscillation) and angular
   momentum to round-off, which the tests check. For a bond i-j
   with unit vector n (i -> j), distance d, angle phi, tangent t = (-n_y, n_x), and the
   rotation of each disk relative to the bond line alpha = theta - phi - a0
   (a0 recorded by dem_bonds_init, wrapped to [-pi, pi)):
       U = kn (d - d0)^2 / 2 + ks s^2 / 2 + kb b^2 / 2,
       s = r_i alpha_i + r_j alpha_j  (shear displacement at the bond),
       b = alpha_j - alpha_i          (relative rotation, bending),
   so that tension F_n = kn (d - d0), shear force F_s = ks s (r_i + r_j) / d
   (on j along t), torques -ks s r_i + kb b on i and -ks s r_j - kb b on j.
   Strength, on the bond's section of half-width R_b = lambda min(r_i, r_j)
   (area A = 2 R_b, second moment I = 2 R_b^3 / 3, unit thickness), as in
   Potyondy and Cundall's beam criterion:
       tensile  sigma = F_n / A + |M| R_b / I  >= bond_tensile_strength, M = kb b
       shear    tau   = |F_s| / A              >= bond_shear_strength
   break the bond (checked on every force evaluation, before its force is
   applied; an optional per-bond factor b.strength[k] scales both strengths,
   for samples with a spread of strengths); b.broken[k] = 1 stays set, and a broken pair interacts as two
   unbonded disks (contact only). s->n_broken counts the bonds broken in the
   last step, s->broken_list (optional, capacity broken_cap) lists them.
   Elastic constants of the bonded triangular lattice (nearest-neighbour
   bonds, spacing d, cell area sqrt(3) d^2 / 2, uniform strain, no net
   rotation): the energy density gives the 2D Lame constants
   lambda = sqrt(3) (kn - ks) / 4, mu = sqrt(3) (kn + ks) / 4, hence
       E  = 2 sqrt(3) kn (kn + ks) / (3 kn + ks)   (N/m: force per length)
       nu = (kn - ks) / (3 kn + ks)
   (central springs, ks = 0: E = 2 kn / sqrt(3), nu = 1/3; kb plays no part).

   CONTACTS (dem_contacts, the Verlet list and its history)
   Touching unbonded disks (overlap delta = r_i + r_j - d > 0) and disks
   touching a wall (delta = r_i - (x - p) . n_wall > 0):
       normal      F_n = max(0, kn delta - c v_n),  c = 2 zeta sqrt(m_eff kn),
                   zeta = -ln e / sqrt(pi^2 + ln^2 e) (e: restitution; e = 1 no
                   dashpot; m_eff = m_i m_j / (m_i + m_j), m_i for a wall).
                   The force is cut at zero (no pull as the disks part), so
                   the rebound is above e: e = 0.5 rebounds at 0.55, and as
                   e -> 0 it tends to e^-2 = 0.135, the critically damped
                   limit (tests/test_extremes_mech.c)
       tangential  u_t += v_t dt (v_t the sliding velocity of the contact
                   points, rotation included), F_t = -kt u_t, and when
                   |F_t| > mu F_n the spring is cut back to |F_t| = mu F_n
                   (Coulomb slip). u_t is kept per pair in the list, carried
                   across rebuilds, and reset when the pair separates.
   The list holds every pair within r_i + r_j + skin (bonded pairs included,
   skipped while their bond is intact) and every disk within r_i + skin of a
   wall; it is rebuilt (an O(n) cell grid, cells at least 2 r_max + skin wide,
   at most 2n + 16 of them) when some disk or wall would end a step more than
   skin / 2 from its place at the last rebuild, so no contact is ever missed.
   A full list returns DEM_ERR_CAPACITY before anything moves. Contact forces
   are equal and opposite (linear momentum is conserved); the tangential force
   acts at each disk's surface along n, so with overlap its torques do not
   balance exactly (angular momentum changes by O(overlap / r)), as in most
   DEM codes. Bonds conserve both.

   WALLS (dem_walls): straight lines through (px, py) with unit normal
   (nx, ny) pointing to the disks' side. DEM_WALL_VELOCITY walls move at
   (vx, vy); DEM_WALL_FORCE walls (mass, fext_x, fext_y) are integrated like
   disks. After each step w.fx, w.fy hold the force the disks exert on each
   wall (for stress-strain curves: stress = -w.fy / width).

   INTEGRATOR (dem_step): velocity Verlet,
       v += dt/2 F/m;  x += dt v;  F = F(x, v);  v += dt/2 F/m
   (theta, omega, torque and I likewise), second order and symplectic for the
   conservative part (bonds, contact springs); the velocity-dependent forces
   (dashpot, friction increment, damping) see the half-step velocity.
   Damping of free disks, both optional: local (Cundall) F -= alpha |F| sign(v)
   per component, and viscous F -= gamma m v (torque -= gamma I omega).
   What a step pays for is what the scene uses: with prm.rotation = 0 no
   torque is summed and theta, omega are not integrated; central bonds
   (bond_ks = bond_kb = 0) skip the bond angles (tracked from step to step
   without atan2 in double builds, see dem__bond_eval_tracked); friction 0
   or contact_kt = 0 skips the tangential springs; infinite strengths skip
   the breaking test; restitution 1 skips the dashpot.
   Critical step (dem_critical_dt):
       dt_crit = min_i min( sqrt(m_i / k), sqrt(I_i / (k r_i^2 + kb)) ),
       k = max(contact_kn, contact_kt, bond_kn, bond_ks);
   take dt = 0.1 .. 0.2 dt_crit. A step that would move a disk or wall more
   than skin / 2 is refused (DEM_ERR_BLOW_UP, nothing changed); after a step,
   a non-finite position or velocity gives DEM_ERR_NON_FINITE and an overlap
   beyond the smaller radius DEM_ERR_BLOW_UP (the state is then kept for
   inspection, not rolled back): a run that blows up never goes on silently.

   MECHANICS API, IN THE ORDER A USER CALLS IT
     dem_system s = dem_default_system();     s.prm = dem_default_params() inside
     point s.p, s.b, s.w, s.c at your arrays (s.c.cap = their length)
     dem_work_ints(n, n_bonds, n_walls, cap), dem_work_reals(...)  -> s.iwork, s.rwork
     dem_bonds_init(&s)                       rest lengths and angles from the present state
     dem_check(&s, check_rest, &where)        full validation, each failure its own status
     dem_critical_dt(&s)                      dt_crit (formula above)
     dem_prepare(&s)                          Verlet list and first forces
     dem_step(&s, dt)                         one step; s.n_broken, s.w.fx/fy, s.n_touching
     dem_energies(&s, &e)                     kinetic, rotational, bond, contact; P, L
     dem_bond_state_of(&s, k, &st)            a bond's forces, stresses, energy
     dem_status_message(status)
   Random dense packing: dem_pack_work_reals(n), dem_pack_work_ints(n),
     dem_random_pack(&spec, x, y, r, rwork, iwork, box)  (then bond touching
     pairs yourself, e.g. gap below 1e-2 r, and dem_bonds_init)
   Defaults (dem_default_params): kn = kt = 1 N/m, e = 1, mu = 0.5 (walls too),
   bond kn = ks = 1 N/m, kb = 0, lambda = 1, strengths HUGE_VAL (unbreakable),
   no damping, no gravity, skin 0.1 m, rotation on: set every field in your units.

   EXAMPLE (a bonded hexagonal sample squeezed by a wall)
     dem_system s = dem_default_system();
     s.p.n = np; s.p.x = x; ... s.b.n = nl; s.b.i = li; s.b.j = lj; ...
     s.w.n = 2; ... s.c.cap = cap; s.c.i = ci; ...
     s.iwork = your_ints;  (dem_work_ints(np, nl, 2, cap) of them; s.rwork likewise)
     s.prm.bond_kn = 1e6; s.prm.bond_tensile_strength = 1e5; s.prm.local_damping = 0.7;
     dem_bonds_init(&s);
     int st = dem_check(&s, 1, NULL);
     double dt = 0.1 * dem_critical_dt(&s);
     if (st == DEM_OK) st = dem_prepare(&s);
     while (st == DEM_OK && s.t < t_end) st = dem_step(&s, dt);
     if (st) fprintf(stderr, "%s\n", dem_status_message(st));

   THE HEXAGONAL PACKING
   Rows k = 0 .. rows-1 from the bottom, centres at y = r + k sqrt(3) r.
     sealed sides (periodic_x = 0): even rows hold cols disks at x = r + 2 r i,
       odd rows cols-1 disks at x = 2r + 2 r i, so both sides are flush with
       x = 0 and x = 2 r cols. The paper's sample is rows = 68, cols = 30:
       2006 disks and 5824 links.
       links = sum over rows of (n_row - 1) + (rows - 1) 2 (cols - 1).
     periodic sides (periodic_x = 1): every row holds cols disks, even rows at
       x = r + 2 r i, odd rows at x = 2 r i, period 2 r cols; the last disk of a
       row is linked to the first. Needs cols >= 3 (else links repeat).
       links = rows cols + (rows - 1) 2 cols.
   Disks are numbered row by row, left to right; every link has i < j except
   the periodic wrap links, and links are listed in increasing i.
   The Voronoi cell of a disk in the packing has area (sqrt(3)/2)(2r)^2
   (dem_hex_cell_area), the measure coaldiff.h divides amounts by.

   PACKING API
     dem_hex_counts(&spec, &n_particles, &n_links)     sizes, to allocate
     dem_hex_build(&spec, x, y, row, cap_p, li, lj, cap_l)
     dem_hex_cell_area(r), dem_hex_row_spacing(r), dem_hex_width(&spec)
     dem_status_message(status)

   CONFIGURATION (define before including)
     DEM_REAL   floating type of the caller's arrays (default double); the
                force laws are evaluated in double either way
     DEM_FN     function attributes (default static inline)

   LICENCE: MIT (see coaldiff.h for the full text).
*/
#ifndef DEM_H
#define DEM_H

#include <math.h>
#include <stddef.h>
#include <string.h>

#ifndef DEM_REAL
#define DEM_REAL double
#endif
#ifndef DEM_FN
#define DEM_FN static inline
#endif

typedef DEM_REAL dem_real;

#define DEM__STATUS_LIST(X)                                                          \
    X(DEM_OK, 0, "ok")                                                                \
    X(DEM_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, negative count, too few rows or columns, radius not positive and finite, bad packing spec)") \
    X(DEM_ERR_CAPACITY, -2, "a caller buffer is too small (packing arrays or contact list: nothing was changed; broken-bond list: the step was taken, all breaks counted)") \
    X(DEM_ERR_TOO_LARGE, -3, "the packing has more particles or links than an int can count") \
    X(DEM_ERR_NON_FINITE, -4, "a position or velocity became NaN or infinite in this step (the state is kept for inspection)") \
    X(DEM_ERR_BLOW_UP, -5, "an overlap exceeded a radius, or a particle or wall would move more than half the skin in one step (time step too large)") \
    X(DEM_ERR_BAD_PARTICLE, -6, "a particle radius, mass or moment of inertia is not positive and finite, or its flag is unknown") \
    X(DEM_ERR_BAD_STATE, -7, "a particle position, angle, velocity, angular velocity or external force is not finite") \
    X(DEM_ERR_BAD_BOND, -8, "a bond index is out of range, a bond joins a particle to itself, its rest length is not positive and finite, or its strength factor is not positive and finite") \
    X(DEM_ERR_BAD_WALL, -9, "a wall normal is not of unit length, its drive mode is unknown, a force-driven wall has no positive mass, or a wall value is not finite") \
    X(DEM_ERR_BAD_PARAMS, -10, "a parameter is out of range (negative or non-finite stiffness, friction or damping; restitution outside (0,1]; local damping outside [0,1); strength not positive; skin not positive)") \
    X(DEM_ERR_BAD_STEP, -11, "the time step is not positive and finite") \
    X(DEM_ERR_NO_WORK, -12, "the work buffers are missing or the system was changed in size since they were sized (dem_work_ints / dem_work_reals)")

enum {
#define DEM__ENUM(name, value, text) name = value,
    DEM__STATUS_LIST(DEM__ENUM)
#undef DEM__ENUM
    DEM__STATUS_END
};

DEM_FN const char *dem_status_message(int status) {
    switch (status) {
#define DEM__CASE(name, value, text) case value: return #name ": " text;
        DEM__STATUS_LIST(DEM__CASE)
#undef DEM__CASE
    default: return "unknown dem status";
    }
}

/* ---- the regular hexagonal packing ----------------------------------------- */

typedef struct dem_hex {
    int rows;          /* number of rows, >= 1 */
    int cols;          /* disks in the even rows (and in every row when periodic) */
    dem_real radius;   /* disk radius r > 0 */
    int periodic_x;    /* 0: sealed, flush sides; 1: periodic in x */
} dem_hex;

DEM_FN dem_real dem_hex_cell_area(dem_real r) { return (dem_real)(2 * sqrt(3.0)) * r * r; }
DEM_FN dem_real dem_hex_row_spacing(dem_real r) { return (dem_real)sqrt(3.0) * r; }
/* Width of the sample: 2 r cols (the period when periodic_x). */
DEM_FN dem_real dem_hex_width(const dem_hex *h) { return 2 * h->radius * (dem_real)h->cols; }

DEM_FN int dem__hex_valid(const dem_hex *h) {
    double r;
    if (!h || h->rows < 1 || h->cols < 1) return 0;
    r = (double)h->radius;
    if (!(r > 0) || r - r != 0) return 0;
    if (h->periodic_x) return h->cols >= 3;
    return h->rows == 1 || h->cols >= 2;
}

DEM_FN int dem__hex_row_count(const dem_hex *h, int k) {
    return h->periodic_x || k % 2 == 0 ? h->cols : h->cols - 1;
}

DEM_FN int dem_hex_counts(const dem_hex *h, int *n_particles, int *n_links) {
    double np, nl;
    if (!dem__hex_valid(h)) return DEM_ERR_INVALID_ARGUMENT;
    if (h->periodic_x) {
        np = (double)h->rows * h->cols;
        nl = np + 2.0 * (h->rows - 1) * h->cols;
    } else {
        int even = (h->rows + 1) / 2, odd = h->rows / 2;
        np = (double)even * h->cols + (double)odd * (h->cols - 1);
        nl = (double)even * (h->cols - 1) + (double)odd * (h->cols - 2 > 0 ? h->cols - 2 : 0) +
             2.0 * (h->rows - 1) * (h->cols - 1);
    }
    if (np > 2147483647.0 || nl > 2147483647.0) return DEM_ERR_TOO_LARGE;
    if (n_particles) *n_particles = (int)np;
    if (n_links) *n_links = (int)nl;
    return DEM_OK;
}

/* Index of disk i of row k, with i taken modulo the row when periodic;
   -1 when the disk does not exist. */
DEM_FN int dem__hex_index(const dem_hex *h, int k, int i) {
    int n = dem__hex_row_count(h, k);
    int start = h->periodic_x ? k * h->cols : (k / 2) * (2 * h->cols - 1) + (k % 2) * h->cols;
    if (h->periodic_x) i = ((i % n) + n) % n;
    if (i < 0 || i >= n) return -1;
    return start + i;
}

/* Writes positions (and row numbers, if row != NULL) and links. Fails with
   DEM_ERR_CAPACITY, writing nothing, when a buffer is too small. */
DEM_FN int dem_hex_build(const dem_hex *h, dem_real *x, dem_real *y, int *row, int cap_particles,
                         int *li, int *lj, int cap_links) {
    int np, nl, k, i, m = 0, p = 0;
    int st = dem_hex_counts(h, &np, &nl);
    dem_real r, dy;
    if (st) return st;
    if (!x || !y || (nl > 0 && (!li || !lj))) return DEM_ERR_INVALID_ARGUMENT;
    if (cap_particles < np || cap_links < nl) return DEM_ERR_CAPACITY;
    r = h->radius;
    dy = dem_hex_row_spacing(r);
    for (k = 0; k < h->rows; ++k) {
        int n = dem__hex_row_count(h, k);
        /* odd rows sit r to the right (sealed) or r to the left (periodic) of even rows */
        dem_real x0 = k % 2 == 0 ? r : (h->periodic_x ? 0 : 2 * r);
        /* in an odd row, disk i touches disks i+off and i+off+1 of the next row */
        int up = k % 2 == 0 ? (h->periodic_x ? 0 : -1) : (h->periodic_x ? -1 : 0);
        for (i = 0; i < n; ++i, ++p) {
            int right = dem__hex_index(h, k, i + 1), a, b;
            x[p] = x0 + 2 * r * (dem_real)i;
            y[p] = r + dy * (dem_real)k;
            if (row) row[p] = k;
            if (right >= 0) { li[m] = p; lj[m] = right; ++m; }
            if (k + 1 == h->rows) continue;
            /* upper neighbours at x -/+ r */
            a = dem__hex_index(h, k + 1, i + up);
            b = dem__hex_index(h, k + 1, i + up + 1);
            if (a >= 0) { li[m] = p; lj[m] = a; ++m; }
            if (b >= 0) { li[m] = p; lj[m] = b; ++m; }
        }
    }
    return m == nl ? DEM_OK : DEM_ERR_INVALID_ARGUMENT;
}

/* ==== mechanics ============================================================ */

#define DEM__PI 3.14159265358979323846
#define DEM__TWO_PI 6.28318530717958647692

/* particle flags */
enum { DEM_FREE = 0, DEM_FIXED = 1 };
/* wall drive modes */
enum { DEM_WALL_VELOCITY = 0, DEM_WALL_FORCE = 1 };

/* ---- views on the caller's arrays ---------------------------------------- */

typedef struct dem_particles {
    int n;                            /* number of disks */
    dem_real *x, *y;                  /* centre, m */
    dem_real *vx, *vy;                /* velocity, m/s */
    dem_real *theta, *omega;          /* rotation angle, rad; angular velocity, rad/s */
    dem_real *fx, *fy, *torque;       /* force (N) and torque (N m) of the last evaluation */
    const dem_real *radius;           /* m, > 0 */
    const dem_real *mass;             /* kg, > 0 (used in contacts even when fixed) */
    const dem_real *inertia;          /* kg m^2, > 0; a uniform disk has m r^2 / 2 */
    const unsigned char *flag;        /* DEM_FREE / DEM_FIXED; NULL: all free */
    const dem_real *fx_ext, *fy_ext;  /* optional external force (N) per disk, e.g. a fluid's
                                         drag; added at every force evaluation; NULL: none */
    const dem_real *torque_ext;       /* optional external torque (N m); NULL: none */
} dem_particles;

typedef struct dem_bonds {
    int n;                            /* number of bonds */
    const int *i, *j;                 /* the two disks of each bond */
    dem_real *rest;                   /* rest length d0, m       (dem_bonds_init) */
    dem_real *ai, *aj;                /* theta - phi at bonding  (dem_bonds_init) */
    unsigned char *broken;            /* 0 intact, 1 broken; never set back by dem.h */
    const dem_real *strength;         /* per-bond factor on both strengths (> 0); NULL: all 1 */
} dem_bonds;

typedef struct dem_walls {
    int n;                            /* number of walls */
    dem_real *px, *py;                /* a point of the line, m (moves with the wall) */
    const dem_real *nx, *ny;          /* unit normal pointing into the particles' side */
    dem_real *vx, *vy;                /* velocity, m/s (given, or integrated when force-driven) */
    const unsigned char *mode;        /* DEM_WALL_VELOCITY / DEM_WALL_FORCE; NULL: all velocity */
    const dem_real *mass;             /* kg, force-driven walls only */
    const dem_real *fext_x, *fext_y;  /* applied force, N, force-driven walls only */
    dem_real *fx, *fy;                /* read back: force the particles exert on the wall, N */
} dem_walls;

/* The Verlet list: every disk pair closer than r_i + r_j + skin and every
   disk-wall pair closer than r_i + skin at the last rebuild, with the contact
   history. j >= 0 is a disk (i < j); j < 0 is wall -1 - j. Written by dem.h
   only (the caller provides the arrays and cap). */
typedef struct dem_contacts {
    int n, cap;                       /* entries in use, capacity of the arrays */
    int *i, *j;                       /* the pair */
    int *bond;                        /* index of the bond joining the pair, or -1 */
    dem_real *ut;                     /* tangential spring displacement, m (0 when apart) */
} dem_contacts;

typedef struct dem_params {
    double contact_kn;       /* normal contact spring, N/m (force = kn overlap) */
    double contact_kt;       /* tangential contact spring, N/m */
    double restitution;      /* normal coefficient of restitution e in (0, 1]: a dashpot
                                c = 2 zeta sqrt(m_eff kn), zeta = -ln e / sqrt(pi^2 + ln^2 e) */
    double friction;         /* Coulomb coefficient between disks, >= 0 */
    double wall_friction;    /* Coulomb coefficient between disks and walls, >= 0 */
    double bond_kn;          /* bond normal spring, N/m */
    double bond_ks;          /* bond shear spring, N/m */
    double bond_kb;          /* bond bending spring, N m/rad */
    double bond_lambda;      /* bond half-width R_b = lambda min(r_i, r_j), dimensionless */
    double bond_tensile_strength; /* Pa (per unit thickness: N/m^2); HUGE_VAL: never */
    double bond_shear_strength;   /* Pa; HUGE_VAL: never */
    double local_damping;    /* Cundall's alpha in [0, 1): F -= alpha |F| sign(v) per component */
    double viscous_damping;  /* gamma, 1/s: F -= gamma m v, torque -= gamma I omega */
    double gravity_x, gravity_y; /* body acceleration, m/s^2 */
    double skin;             /* Verlet skin, m, > 0 */
    int rotation;            /* 1: disks rotate (torques, theta, omega); 0: they only
                                translate: no torque is summed, theta and omega stay as
                                they are and contacts ignore omega (a step pays nothing
                                for rotation) */
} dem_params;

typedef struct dem_system {
    dem_particles p;
    dem_bonds b;
    dem_walls w;
    dem_contacts c;
    dem_params prm;
    int *iwork;              /* dem_work_ints(p.n, b.n, w.n, c.cap) ints */
    dem_real *rwork;         /* dem_work_reals(p.n, b.n, w.n, c.cap) reals */
    int *broken_list;        /* optional: bonds that broke in the last step (NULL: not listed) */
    int broken_cap;          /* capacity of broken_list */
    int n_broken;            /* bonds that broke in the last step (all counted, even past cap) */
    long n_broken_total;     /* since dem_prepare */
    int n_touching;          /* contacts (overlapping pairs, disks and walls) at the last evaluation */
    int rebuilds;            /* Verlet list rebuilds since dem_prepare */
    int prepared;            /* set by dem_prepare; sizes recorded there */
    int prep_n, prep_nb, prep_nw, prep_cap;
    double t;                /* time, s, advanced by dem_step */
} dem_system;

/* Defaults: unit stiffnesses, e = 1 (no dashpot), mu = 0.5, bonds of unit
   stiffness and unbreakable, no damping, no gravity, skin 0.1 m. Every field
   is meant to be set by the caller in its own units (all SI). */
DEM_FN dem_params dem_default_params(void) {
    dem_params q;
    q.contact_kn = 1; q.contact_kt = 1; q.restitution = 1;
    q.friction = 0.5; q.wall_friction = 0.5;
    q.bond_kn = 1; q.bond_ks = 1; q.bond_kb = 0; q.bond_lambda = 1;
    q.bond_tensile_strength = HUGE_VAL; q.bond_shear_strength = HUGE_VAL;
    q.local_damping = 0; q.viscous_damping = 0;
    q.gravity_x = 0; q.gravity_y = 0;
    q.skin = 0.1;
    q.rotation = 1;
    return q;
}

/* An empty system with dem_default_params(); point its views at your arrays. */
DEM_FN dem_system dem_default_system(void) {
    dem_system s;
    memset(&s, 0, sizeof s);
    s.prm = dem_default_params();
    return s;
}

/* Moment of inertia of a uniform disk (a cylinder about its axis): m r^2 / 2. */
DEM_FN dem_real dem_disk_inertia(dem_real m, dem_real r) { return m * r * r / 2; }

/* ---- work buffers ---------------------------------------------------------- */

DEM_FN size_t dem__cells_max(int n) { return 2 * (size_t)(n > 0 ? n : 0) + 16; }

/* Ints of scratch the Verlet list needs: grid cells (2n + 16 + 1), the cell
   lists (n), a bond adjacency (n + 1 + 2 n_bonds), the old list's index
   (n + 1) and the new list (3 cap). */
DEM_FN size_t dem_work_ints(int n_particles, int n_bonds, int n_walls, int cap_contacts) {
    size_t n = (size_t)(n_particles > 0 ? n_particles : 0);
    (void)n_walls;
    return dem__cells_max(n_particles) + 1 + n + (n + 1) + 2 * (size_t)(n_bonds > 0 ? n_bonds : 0) +
           (n + 1) + 3 * (size_t)(cap_contacts > 0 ? cap_contacts : 0);
}
/* Reals: reference positions of the disks (2n) and walls (2 n_walls), the
   new list's tangential springs (cap), and each bond's tracked angle and
   direction (3 n_bonds). */
DEM_FN size_t dem_work_reals(int n_particles, int n_bonds, int n_walls, int cap_contacts) {
    return 2 * (size_t)(n_particles > 0 ? n_particles : 0) + 2 * (size_t)(n_walls > 0 ? n_walls : 0) +
           (size_t)(cap_contacts > 0 ? cap_contacts : 0) + 3 * (size_t)(n_bonds > 0 ? n_bonds : 0);
}

/* ---- validation ------------------------------------------------------------ */

DEM_FN int dem__finite(double v) { return v == v && v - v == 0; }
DEM_FN int dem__flag(const dem_particles *p, int i) { return p->flag ? (int)p->flag[i] : DEM_FREE; }
DEM_FN int dem__wmode(const dem_walls *w, int k) { return w->mode ? (int)w->mode[k] : DEM_WALL_VELOCITY; }

/* Null pointers and negative counts (cheap, run by every call). */
DEM_FN int dem__check_views(const dem_system *s) {
    const dem_particles *p;
    if (!s) return DEM_ERR_INVALID_ARGUMENT;
    p = &s->p;
    if (p->n < 0 || s->b.n < 0 || s->w.n < 0 || s->c.cap < 0) return DEM_ERR_INVALID_ARGUMENT;
    if (p->n > 0 && (!p->x || !p->y || !p->vx || !p->vy || !p->theta || !p->omega || !p->fx ||
                     !p->fy || !p->torque || !p->radius || !p->mass || !p->inertia))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->b.n > 0 && (!s->b.i || !s->b.j || !s->b.rest || !s->b.ai || !s->b.aj || !s->b.broken))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->w.n > 0 && (!s->w.px || !s->w.py || !s->w.nx || !s->w.ny || !s->w.vx || !s->w.vy ||
                       !s->w.fx || !s->w.fy))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->c.cap > 0 && (!s->c.i || !s->c.j || !s->c.bond || !s->c.ut)) return DEM_ERR_INVALID_ARGUMENT;
    if (s->broken_cap < 0 || (s->broken_cap > 0 && !s->broken_list)) return DEM_ERR_INVALID_ARGUMENT;
    return DEM_OK;
}

DEM_FN int dem__check_params(const dem_params *q) {
    double nonneg[9];
    int k;
    nonneg[0] = q->contact_kn; nonneg[1] = q->contact_kt; nonneg[2] = q->friction;
    nonneg[3] = q->wall_friction; nonneg[4] = q->bond_kn; nonneg[5] = q->bond_ks;
    nonneg[6] = q->bond_kb; nonneg[7] = q->viscous_damping; nonneg[8] = q->bond_lambda;
    for (k = 0; k < 9; ++k)
        if (!dem__finite(nonneg[k]) || nonneg[k] < 0) return DEM_ERR_BAD_PARAMS;
    if (!(q->restitution > 0 && q->restitution <= 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->local_damping >= 0 && q->local_damping < 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_tensile_strength > 0) || !(q->bond_shear_strength > 0)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_lambda > 0)) return DEM_ERR_BAD_PARAMS;
    if (!dem__finite(q->gravity_x) || !dem__finite(q->gravity_y)) return DEM_ERR_BAD_PARAMS;
    if (!(q->skin > 0) || !dem__finite(q->skin)) return DEM_ERR_BAD_PARAMS;
    if (q->rotation != 0 && q->rotation != 1) return DEM_ERR_BAD_PARAMS;
    return DEM_OK;
}

/* Full validation, a pass over every array (not run by dem_step). On failure
   *where (if not NULL) is the offending particle, bond or wall, -1 for the
   parameters or the views. Bonds' rest lengths are checked after
   dem_bonds_init only if check_rest is non-zero. Changes nothing. */
DEM_FN int dem_check(const dem_system *s, int check_rest, int *where) {
    int k, st = dem__check_views(s), w = -1;
    if (where) *where = -1;
    if (st) return st;
    if ((st = dem__check_params(&s->prm)) != DEM_OK) return st;
    for (k = 0; k < s->p.n; ++k) {
        const dem_particles *p = &s->p;
        int f = dem__flag(p, k);
        w = k;
        if (!(p->radius[k] > 0) || !dem__finite(p->radius[k]) || !(p->mass[k] > 0) ||
            !dem__finite(p->mass[k]) || !(p->inertia[k] > 0) || !dem__finite(p->inertia[k]) ||
            (f != DEM_FREE && f != DEM_FIXED)) { st = DEM_ERR_BAD_PARTICLE; break; }
        if (!dem__finite(p->x[k]) || !dem__finite(p->y[k]) || !dem__finite(p->vx[k]) ||
            !dem__finite(p->vy[k]) || !dem__finite(p->theta[k]) || !dem__finite(p->omega[k]) ||
            (p->fx_ext && !dem__finite(p->fx_ext[k])) || (p->fy_ext && !dem__finite(p->fy_ext[k])) ||
            (p->torque_ext && !dem__finite(p->torque_ext[k]))) {
            st = DEM_ERR_BAD_STATE; break;
        }
    }
    for (k = 0; st == DEM_OK && k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        w = k;
        if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n || a == c) st = DEM_ERR_BAD_BOND;
        else if (check_rest && (!(s->b.rest[k] > 0) || !dem__finite(s->b.rest[k]) ||
                                !dem__finite(s->b.ai[k]) || !dem__finite(s->b.aj[k])))
            st = DEM_ERR_BAD_BOND;
        else if (s->b.strength && (!(s->b.strength[k] > 0) || !dem__finite(s->b.strength[k])))
            st = DEM_ERR_BAD_BOND;
    }
    for (k = 0; st == DEM_OK && k < s->w.n; ++k) {
        const dem_walls *wl = &s->w;
        double nn = (double)wl->nx[k] * wl->nx[k] + (double)wl->ny[k] * wl->ny[k];
        int m = dem__wmode(wl, k);
        w = k;
        if (!(fabs(nn - 1) < 1e-6) || !dem__finite(wl->px[k]) || !dem__finite(wl->py[k]) ||
            !dem__finite(wl->vx[k]) || !dem__finite(wl->vy[k]) ||
            (m != DEM_WALL_VELOCITY && m != DEM_WALL_FORCE)) st = DEM_ERR_BAD_WALL;
        else if (m == DEM_WALL_FORCE &&
                 (!wl->mass || !wl->fext_x || !wl->fext_y || !(wl->mass[k] > 0) ||
                  !dem__finite(wl->mass[k]) || !dem__finite(wl->fext_x[k]) || !dem__finite(wl->fext_y[k])))
            st = DEM_ERR_BAD_WALL;
    }
    if (st && where) *where = w;
    return st;
}

/* ---- bonds ----------------------------------------------------------------- */

/* Bonds every listed pair in its present position: rest length = present
   distance, reference angles from the present rotations, all intact. */
DEM_FN int dem_bonds_init(dem_system *s) {
    int k, st = dem__check_views(s);
    if (st) return st;
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx, dy;
        if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n || a == c) return DEM_ERR_BAD_BOND;
        dx = (double)s->p.x[c] - s->p.x[a];
        dy = (double)s->p.y[c] - s->p.y[a];
        if (!(dx * dx + dy * dy > 0)) return DEM_ERR_BAD_BOND;
    }
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx = (double)s->p.x[c] - s->p.x[a], dy = (double)s->p.y[c] - s->p.y[a];
        double phi = atan2(dy, dx);
        s->b.rest[k] = (dem_real)sqrt(dx * dx + dy * dy);
        s->b.ai[k] = (dem_real)((double)s->p.theta[a] - phi);
        s->b.aj[k] = (dem_real)((double)s->p.theta[c] - phi);
        s->b.broken[k] = 0;
    }
    return DEM_OK;
}

/* The state of one bond: tension fn (N, > 0 pulls the disks together),
   shear force fs (N, on disk j along t = (-n_y, n_x)), bending moment m (N m),
   the stresses on its section and its stored energy (J). */
typedef struct dem_bond_state {
    double nx, ny, d;        /* unit vector i -> j, distance */
    double fn, fs, m;
    double s_shear, bend;    /* shear displacement s (m), relative rotation b (rad) */
    double sigma, tau;       /* tensile stress fn/A + |m| R_b / I, shear stress |fs| / A, Pa */
    double energy;
} dem_bond_state;

/* x wrapped to [-pi, pi): remainder(x, 2 pi) but for ties, at a fraction of
   its cost (it was a quarter of a bonded step; bench/bench_dem.c). */
DEM_FN double dem__wrap(double x) { return x - DEM__TWO_PI * floor(x / DEM__TWO_PI + 0.5); }

/* Whether bonds need their angles: a central bond (ks = kb = 0) has no
   shear or bending term, so its step skips the angles altogether
   (bench/bench_scene.c, feature_bond_angles). */
DEM_FN int dem__bonds_angular(const dem_params *q) { return q->bond_ks != 0 || q->bond_kb != 0; }

DEM_FN void dem__bond_eval(const dem_system *s, int k, dem_bond_state *o) {
    const dem_particles *p = &s->p;
    const dem_params *q = &s->prm;
    int a = s->b.i[k], c = s->b.j[k];
    double ri = p->radius[a], rj = p->radius[c];
    double dx = (double)p->x[c] - p->x[a], dy = (double)p->y[c] - p->y[a];
    double d = sqrt(dx * dx + dy * dy), sh = 0, bend = 0;
    double stretch = d - s->b.rest[k];
    if (dem__bonds_angular(q)) {
        double phi = atan2(dy, dx);
        double al_i = dem__wrap((double)p->theta[a] - phi - s->b.ai[k]);
        double al_j = dem__wrap((double)p->theta[c] - phi - s->b.aj[k]);
        sh = ri * al_i + rj * al_j;
        bend = dem__wrap(al_j - al_i);
    }
    double rb = q->bond_lambda * (ri < rj ? ri : rj), area = 2 * rb, inert = 2 * rb * rb * rb / 3;
    o->d = d;
    o->nx = d > 0 ? dx / d : 1;
    o->ny = d > 0 ? dy / d : 0;
    o->fn = q->bond_kn * stretch;
    o->fs = d > 0 ? q->bond_ks * sh * (ri + rj) / d : 0;
    o->m = q->bond_kb * bend;
    o->s_shear = sh;
    o->bend = bend;
    o->sigma = o->fn / area + fabs(o->m) * rb / inert;
    o->tau = fabs(o->fs) / area;
    o->energy = 0.5 * (q->bond_kn * stretch * stretch + q->bond_ks * sh * sh + q->bond_kb * bend * bend);
}

/* Public read-back of bond k (intact or not: the springs as if intact). */
DEM_FN int dem_bond_state_of(const dem_system *s, int k, dem_bond_state *out) {
    if (dem__check_views(s) || !out || k < 0 || k >= s->b.n) return DEM_ERR_INVALID_ARGUMENT;
    dem__bond_eval(s, k, out);
    return DEM_OK;
}

/* ---- the Verlet list --------------------------------------------------------- */

DEM_FN int dem__ok_work(const dem_system *s) {
    return s->iwork && s->rwork && s->prepared && s->prep_n == s->p.n && s->prep_nb == s->b.n &&
           s->prep_nw == s->w.n && s->prep_cap == s->c.cap;
}

/* Layout of the work buffers. */
typedef struct dem__work {
    int *cell_start, *cell_list, *bond_start, *bond_adj, *old_start, *ni, *nj, *nbond;
    dem_real *xref, *yref, *wref, *nut;
    dem_real *bphi, *bux, *buy; /* each bond's angle phi (continuous) and unit direction */
    size_t ncells_max;
} dem__work;

DEM_FN dem__work dem__layout(const dem_system *s) {
    dem__work k;
    size_t n = (size_t)s->p.n;
    k.ncells_max = dem__cells_max(s->p.n);
    k.cell_start = s->iwork;
    k.cell_list = k.cell_start + k.ncells_max + 1;
    k.bond_start = k.cell_list + n;
    k.bond_adj = k.bond_start + n + 1;
    k.old_start = k.bond_adj + 2 * (size_t)s->b.n;
    k.ni = k.old_start + n + 1;
    k.nj = k.ni + s->c.cap;
    k.nbond = k.nj + s->c.cap;
    k.xref = s->rwork;
    k.yref = k.xref + n;
    k.wref = k.yref + n;
    k.nut = k.wref + 2 * (size_t)s->w.n;
    k.bphi = k.nut + s->c.cap;
    k.bux = k.bphi + s->b.n;
    k.buy = k.bux + s->b.n;
    return k;
}

/* Rebuilds the list at the present positions, carrying every tangential
   spring of a pair that stays listed. On DEM_ERR_CAPACITY (or
   DEM_ERR_BAD_STATE, a position not finite) nothing changes. */
DEM_FN int dem__rebuild(dem_system *s) {
    const dem_particles *p = &s->p;
    dem__work wk = dem__layout(s);
    int n = p->n, i, k, m = 0, nx = 1, ny = 1, cx, cy;
    double xmin = 0, xmax = 0, ymin = 0, ymax = 0, rmax = 0, h, skin = s->prm.skin;
    /* bounding box and largest radius */
    for (i = 0; i < n; ++i) {
        double x = p->x[i], y = p->y[i];
        if (!dem__finite(x) || !dem__finite(y)) return DEM_ERR_BAD_STATE;
        if (i == 0 || x < xmin) xmin = x;
        if (i == 0 || x > xmax) xmax = x;
        if (i == 0 || y < ymin) ymin = y;
        if (i == 0 || y > ymax) ymax = y;
        if (p->radius[i] > rmax) rmax = p->radius[i];
    }
    h = 2 * rmax + skin;
    for (;;) { /* cells of side h >= 2 rmax + skin, at most 2n + 16 of them */
        double fx = floor((xmax - xmin) / h) + 1, fy = floor((ymax - ymin) / h) + 1;
        if (fx * fy <= (double)wk.ncells_max) { nx = (int)fx; ny = (int)fy; break; }
        h *= 1.5;
    }
    memset(wk.cell_start, 0, sizeof(int) * ((size_t)nx * ny + 1));
    for (i = 0; i < n; ++i) {
        cx = (int)((p->x[i] - xmin) / h); cy = (int)((p->y[i] - ymin) / h);
        if (cx >= nx) cx = nx - 1;
        if (cy >= ny) cy = ny - 1;
        wk.cell_start[cy * nx + cx + 1]++;
    }
    for (k = 0; k < nx * ny; ++k) wk.cell_start[k + 1] += wk.cell_start[k];
    for (i = 0; i < n; ++i) { /* counting sort; cell_start runs ahead, shifted back below */
        cx = (int)((p->x[i] - xmin) / h); cy = (int)((p->y[i] - ymin) / h);
        if (cx >= nx) cx = nx - 1;
        if (cy >= ny) cy = ny - 1;
        wk.cell_list[wk.cell_start[cy * nx + cx]++] = i;
    }
    for (k = nx * ny; k > 0; --k) wk.cell_start[k] = wk.cell_start[k - 1];
    wk.cell_start[0] = 0;
    /* bond adjacency: bonds of each disk */
    memset(wk.bond_start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->b.n; ++k) { wk.bond_start[s->b.i[k] + 1]++; wk.bond_start[s->b.j[k] + 1]++; }
    for (i = 0; i < n; ++i) wk.bond_start[i + 1] += wk.bond_start[i];
    for (k = 0; k < s->b.n; ++k) {
        wk.bond_adj[wk.bond_start[s->b.i[k]]++] = k;
        wk.bond_adj[wk.bond_start[s->b.j[k]]++] = k;
    }
    for (i = n; i > 0; --i) wk.bond_start[i] = wk.bond_start[i - 1];
    wk.bond_start[0] = 0;
    /* index of the old list (grouped by i in increasing order) */
    memset(wk.old_start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->c.n; ++k) wk.old_start[s->c.i[k] + 1]++;
    for (i = 0; i < n; ++i) wk.old_start[i + 1] += wk.old_start[i];
    for (i = 0; i < n; ++i) {
        double xi = p->x[i], yi = p->y[i], ri = p->radius[i];
        int ccx = (int)((xi - xmin) / h), ccy = (int)((yi - ymin) / h), ax, ay, e, w;
        if (ccx >= nx) ccx = nx - 1;
        if (ccy >= ny) ccy = ny - 1;
        for (ay = ccy - 1; ay <= ccy + 1; ++ay) {
            if (ay < 0 || ay >= ny) continue;
            for (ax = ccx - 1; ax <= ccx + 1; ++ax) {
                int cell = ay * nx + ax;
                if (ax < 0 || ax >= nx) continue;
                for (e = wk.cell_start[cell]; e < wk.cell_start[cell + 1]; ++e) {
                    int j = wk.cell_list[e], bb, o;
                    double dx, dy, cut;
                    dem_real ut = 0;
                    if (j <= i) continue;
                    dx = (double)p->x[j] - xi; dy = (double)p->y[j] - yi;
                    cut = ri + p->radius[j] + skin;
                    if (dx * dx + dy * dy >= cut * cut) continue;
                    if (m >= s->c.cap) return DEM_ERR_CAPACITY;
                    bb = -1;
                    for (o = wk.bond_start[i]; o < wk.bond_start[i + 1]; ++o) {
                        int q = wk.bond_adj[o];
                        if (s->b.i[q] + s->b.j[q] - i == j) { bb = q; if (!s->b.broken[q]) break; }
                    }
                    for (o = wk.old_start[i]; o < wk.old_start[i + 1]; ++o)
                        if (s->c.j[o] == j) { ut = s->c.ut[o]; break; }
                    wk.ni[m] = i; wk.nj[m] = j; wk.nbond[m] = bb; wk.nut[m] = ut; ++m;
                }
            }
        }
        for (w = 0; w < s->w.n; ++w) {
            double g = (xi - s->w.px[w]) * s->w.nx[w] + (yi - s->w.py[w]) * s->w.ny[w];
            int o;
            dem_real ut = 0;
            if (g >= ri + skin) continue;
            if (m >= s->c.cap) return DEM_ERR_CAPACITY;
            for (o = wk.old_start[i]; o < wk.old_start[i + 1]; ++o)
                if (s->c.j[o] == -1 - w) { ut = s->c.ut[o]; break; }
            wk.ni[m] = i; wk.nj[m] = -1 - w; wk.nbond[m] = -1; wk.nut[m] = ut; ++m;
        }
    }
    /* commit */
    s->c.n = m;
    memcpy(s->c.i, wk.ni, sizeof(int) * (size_t)m);
    memcpy(s->c.j, wk.nj, sizeof(int) * (size_t)m);
    memcpy(s->c.bond, wk.nbond, sizeof(int) * (size_t)m);
    memcpy(s->c.ut, wk.nut, sizeof(dem_real) * (size_t)m);
    for (i = 0; i < n; ++i) { wk.xref[i] = p->x[i]; wk.yref[i] = p->y[i]; }
    for (k = 0; k < s->w.n; ++k) { wk.wref[2 * k] = s->w.px[k]; wk.wref[2 * k + 1] = s->w.py[k]; }
    s->rebuilds++;
    return DEM_OK;
}

/* ---- forces ------------------------------------------------------------------ */

/* The bond's angle phi without atan2, for the stepping path: the angle
   turned since the last evaluation, delta, from the cross and dot products of
   the last and the present unit directions (sin delta, cos delta), as
   asin(sin delta) by its series while |sin delta| < 1e-2 (the s^9 term is
   below 4e-20: exact to rounding; a disk moves far less than that in a
   stable step), else atan2. phi is continuous (not wrapped), so alpha =
   theta - phi - a0 is wrapped only when it leaves [-pi, pi]. Double builds
   only: in float an accumulated angle would drift, so float builds keep
   atan2. The result equals dem__bond_eval's to rounding (tests). */
DEM_FN double dem__wrap_rare(double x) { return x > DEM__PI || x < -DEM__PI ? dem__wrap(x) : x; }

DEM_FN void dem__bond_eval_tracked(const dem_system *s, const dem__work *wk, int k, dem_bond_state *o) {
    const dem_particles *p = &s->p;
    const dem_params *q = &s->prm;
    int a = s->b.i[k], c = s->b.j[k];
    double ri = p->radius[a], rj = p->radius[c];
    double dx = (double)p->x[c] - p->x[a], dy = (double)p->y[c] - p->y[a];
    double d = sqrt(dx * dx + dy * dy), sh = 0, bend = 0, nx = 1, ny = 0, inv_d = 0;
    double stretch = d - s->b.rest[k];
    /* section: half-width R_b, A = 2 R_b, I = 2 R_b^3 / 3, so sigma = F_n / (2 R_b) +
       1.5 |M| / R_b^2 and tau = |F_s| / (2 R_b): one division for the three */
    double inv_rb = 1 / (q->bond_lambda * (ri < rj ? ri : rj));
    if (d > 0) { inv_d = 1 / d; nx = dx * inv_d; ny = dy * inv_d; }
    if (dem__bonds_angular(q)) {
        double ux = wk->bux[k], uy = wk->buy[k], sn = ux * ny - uy * nx, cs = ux * nx + uy * ny, dphi, phi;
        if (cs > 0 && sn < 1e-2 && sn > -1e-2) {
            double s2 = sn * sn;
            dphi = sn * (1 + s2 * (1.0 / 6 + s2 * (3.0 / 40 + s2 * (5.0 / 112))));
        } else {
            dphi = atan2(sn, cs);
        }
        phi = wk->bphi[k] + dphi;
        wk->bphi[k] = (dem_real)phi; wk->bux[k] = (dem_real)nx; wk->buy[k] = (dem_real)ny;
        {
            double al_i = dem__wrap_rare((double)p->theta[a] - phi - s->b.ai[k]);
            double al_j = dem__wrap_rare((double)p->theta[c] - phi - s->b.aj[k]);
            sh = ri * al_i + rj * al_j;
            bend = dem__wrap_rare(al_j - al_i);
        }
    }
    o->d = d; o->nx = nx; o->ny = ny;
    o->fn = q->bond_kn * stretch;
    o->fs = q->bond_ks * sh * (ri + rj) * inv_d;
    o->m = q->bond_kb * bend;
    o->s_shear = sh;
    o->bend = bend;
    o->sigma = inv_rb * (0.5 * o->fn + 1.5 * fabs(o->m) * inv_rb);
    o->tau = 0.5 * fabs(o->fs) * inv_rb;
    o->energy = 0; /* (not needed by the step) */
}

/* Starts every bond's tracked angle at its exact value (dem_prepare). */
DEM_FN void dem__bond_track_init(const dem_system *s, const dem__work *wk) {
    const dem_particles *p = &s->p;
    int k;
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx = (double)p->x[c] - p->x[a], dy = (double)p->y[c] - p->y[a], d = sqrt(dx * dx + dy * dy);
        wk->bphi[k] = (dem_real)atan2(dy, dx);
        wk->bux[k] = (dem_real)(d > 0 ? dx / d : 1);
        wk->buy[k] = (dem_real)(d > 0 ? dy / d : 0);
    }
}

#define DEM__TRACK_ANGLES (sizeof(dem_real) >= sizeof(double))

DEM_FN double dem__zeta(double e) {
    double l = log(e);
    return e >= 1 ? 0 : -l / sqrt(DEM__PI * DEM__PI + l * l);
}

/* Evaluates every force and torque at the present positions, with the
   velocities as they are (the half-step velocities inside dem_step);
   tangential springs advance by v_t dt. Returns DEM_ERR_BLOW_UP for an
   overlap beyond a radius, DEM_ERR_CAPACITY when more bonds broke than
   broken_list holds (all of them are marked broken either way). */
DEM_FN int dem__forces(dem_system *s, double dt) {
    dem_particles *p = &s->p;
    const dem_params *q = &s->prm;
    int n = p->n, i, k, st = DEM_OK, listed = 0, rot = q->rotation;
    int breaks = q->bond_tensile_strength < HUGE_VAL || q->bond_shear_strength < HUGE_VAL;
    double zeta = dem__zeta(q->restitution);
    dem__work wk = dem__layout(s);
    s->n_broken = 0;
    s->n_touching = 0;
    for (i = 0; i < n; ++i) {
        p->fx[i] = (dem_real)(p->mass[i] * q->gravity_x + (p->fx_ext ? (double)p->fx_ext[i] : 0.0));
        p->fy[i] = (dem_real)(p->mass[i] * q->gravity_y + (p->fy_ext ? (double)p->fy_ext[i] : 0.0));
        p->torque[i] = rot && p->torque_ext ? p->torque_ext[i] : 0;
    }
    for (k = 0; k < s->w.n; ++k) { s->w.fx[k] = 0; s->w.fy[k] = 0; }
    /* bonds */
    for (k = 0; k < s->b.n; ++k) {
        dem_bond_state b;
        int a, c;
        double fjx, fjy;
        double f;
        if (s->b.broken[k]) continue;
        if (DEM__TRACK_ANGLES) dem__bond_eval_tracked(s, &wk, k, &b);
        else dem__bond_eval(s, k, &b);
        f = s->b.strength ? (double)s->b.strength[k] : 1.0;
        if (breaks && (b.sigma >= f * q->bond_tensile_strength || b.tau >= f * q->bond_shear_strength)) {
            s->b.broken[k] = 1;
            s->n_broken++;
            if (listed < s->broken_cap) s->broken_list[listed++] = k;
            else if (s->broken_list || s->broken_cap) st = DEM_ERR_CAPACITY;
            continue;
        }
        a = s->b.i[k]; c = s->b.j[k];
        fjx = -b.fn * b.nx - b.fs * b.ny;
        fjy = -b.fn * b.ny + b.fs * b.nx;
        p->fx[c] += (dem_real)fjx; p->fy[c] += (dem_real)fjy;
        p->fx[a] -= (dem_real)fjx; p->fy[a] -= (dem_real)fjy;
        if (rot) {
            p->torque[a] += (dem_real)(-q->bond_ks * b.s_shear * p->radius[a] + b.m);
            p->torque[c] += (dem_real)(-q->bond_ks * b.s_shear * p->radius[c] - b.m);
        }
    }
    s->n_broken_total += s->n_broken;
    /* contacts (disk-disk and disk-wall) */
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], wall = c < 0;
        double ri = p->radius[a], rj, dx, dy, d, nx, ny, tx, ty, ov, vrx, vry, vn, vt, meff, fn,
               ft, ut, mu, lim, rmin;
        if (!wall && s->c.bond[k] >= 0 && !s->b.broken[s->c.bond[k]]) continue;
        if (wall) {
            int w = -1 - c;
            double g = ((double)p->x[a] - s->w.px[w]) * s->w.nx[w] + ((double)p->y[a] - s->w.py[w]) * s->w.ny[w];
            ov = ri - g;
            if (ov <= 0) { s->c.ut[k] = 0; continue; }
            nx = -s->w.nx[w]; ny = -s->w.ny[w];
            tx = -ny; ty = nx;
            vrx = s->w.vx[w] - p->vx[a] - (rot ? p->omega[a] * ri * tx : 0);
            vry = s->w.vy[w] - p->vy[a] - (rot ? p->omega[a] * ri * ty : 0);
            meff = p->mass[a];
            mu = q->wall_friction;
            rj = 0;
            rmin = ri;
        } else {
            rj = p->radius[c];
            dx = (double)p->x[c] - p->x[a]; dy = (double)p->y[c] - p->y[a];
            d = sqrt(dx * dx + dy * dy);
            ov = ri + rj - d;
            if (ov <= 0) { s->c.ut[k] = 0; continue; }
            if (d > 0) { nx = dx / d; ny = dy / d; } else { nx = 1; ny = 0; }
            tx = -ny; ty = nx;
            vrx = p->vx[c] - p->vx[a] - (rot ? (p->omega[a] * ri + p->omega[c] * rj) * tx : 0);
            vry = p->vy[c] - p->vy[a] - (rot ? (p->omega[a] * ri + p->omega[c] * rj) * ty : 0);
            meff = (double)p->mass[a] * p->mass[c] / ((double)p->mass[a] + p->mass[c]);
            mu = q->friction;
            rmin = ri < rj ? ri : rj;
        }
        s->n_touching++;
        if (ov > rmin) st = DEM_ERR_BLOW_UP;
        vn = vrx * nx + vry * ny;
        fn = zeta > 0 ? q->contact_kn * ov - 2 * zeta * sqrt(meff * q->contact_kn) * vn : q->contact_kn * ov;
        if (fn < 0) fn = 0;
        ft = 0;
        if (mu > 0 && q->contact_kt > 0) { /* friction off: no tangential spring to keep */
            vt = vrx * tx + vry * ty;
            ut = s->c.ut[k] + vt * dt;
            ft = -q->contact_kt * ut;
            lim = mu * fn;
            if (fabs(ft) > lim) { /* slip: the spring is cut back to the Coulomb limit */
                ft = ft > 0 ? lim : -lim;
                ut = -ft / q->contact_kt;
            }
            s->c.ut[k] = (dem_real)ut;
        } else {
            s->c.ut[k] = 0;
        }
        /* force on the second body: fn n + ft t; torques -r ft on both */
        p->fx[a] -= (dem_real)(fn * nx + ft * tx);
        p->fy[a] -= (dem_real)(fn * ny + ft * ty);
        if (rot) p->torque[a] -= (dem_real)(ri * ft);
        if (wall) {
            s->w.fx[-1 - c] += (dem_real)(fn * nx + ft * tx);
            s->w.fy[-1 - c] += (dem_real)(fn * ny + ft * ty);
        } else {
            p->fx[c] += (dem_real)(fn * nx + ft * tx);
            p->fy[c] += (dem_real)(fn * ny + ft * ty);
            if (rot) p->torque[c] -= (dem_real)(rj * ft);
        }
    }
    /* damping (free disks only) */
    if (q->local_damping > 0 || q->viscous_damping > 0) {
        double al = q->local_damping, ga = q->viscous_damping;
        for (i = 0; i < n; ++i) {
            double f0, v;
            if (dem__flag(p, i) != DEM_FREE) continue;
            v = p->vx[i]; f0 = p->fx[i];
            p->fx[i] = (dem_real)(f0 - al * fabs(f0) * (v > 0 ? 1 : v < 0 ? -1 : 0) - ga * p->mass[i] * v);
            v = p->vy[i]; f0 = p->fy[i];
            p->fy[i] = (dem_real)(f0 - al * fabs(f0) * (v > 0 ? 1 : v < 0 ? -1 : 0) - ga * p->mass[i] * v);
            if (!rot) continue;
            v = p->omega[i]; f0 = p->torque[i];
            p->torque[i] = (dem_real)(f0 - al * fabs(f0) * (v > 0 ? 1 : v < 0 ? -1 : 0) - ga * p->inertia[i] * v);
        }
    }
    return st;
}

/* ---- set-up, time step, step --------------------------------------------------- */

/* Builds the Verlet list at the present positions and evaluates the forces
   (tangential springs as they are). Call once before dem_step, and again
   after changing any count, position by hand, bond or wall. Runs the cheap
   checks (views, parameters), not dem_check. On DEM_ERR_CAPACITY the contact
   list is as it was and the system is not prepared. */
DEM_FN int dem_prepare(dem_system *s) {
    int st = dem__check_views(s);
    if (st) return st;
    if ((st = dem__check_params(&s->prm)) != DEM_OK) return st;
    if (!s->iwork || !s->rwork) return DEM_ERR_NO_WORK;
    s->prepared = 1;
    s->prep_n = s->p.n; s->prep_nb = s->b.n; s->prep_nw = s->w.n; s->prep_cap = s->c.cap;
    if (s->c.n < 0 || s->c.n > s->c.cap) s->c.n = 0;
    { /* keep the contact history only if the old list is one dem.h could have written */
        int k, prev = 0;
        for (k = 0; k < s->c.n; ++k) {
            int a = s->c.i[k], c = s->c.j[k];
            if (a < prev || a >= s->p.n || c >= s->p.n || (c >= 0 && c <= a) || c < -s->w.n) break;
            prev = a;
        }
        if (k < s->c.n) s->c.n = 0;
    }
    s->rebuilds = 0;
    s->n_broken_total = 0;
    if ((st = dem__rebuild(s)) != DEM_OK) { s->prepared = 0; return st; }
    { dem__work wk = dem__layout(s); dem__bond_track_init(s, &wk); }
    st = dem__forces(s, 0);
    return st == DEM_ERR_CAPACITY ? DEM_OK : st;
}

/* Critical time step estimate, s:
     dt_crit = min over disks i of min( sqrt(m_i / k), sqrt(I_i / (k r_i^2 + k_b)) )
   with k = max(contact_kn, contact_kt, bond_kn, bond_ks) the stiffest spring
   and k_b = bond_kb: the period / (2 pi) of disk i on its stiffest spring,
   in translation and in rotation. Velocity Verlet on a disk held by Z such
   springs is unstable above 2 / sqrt(2 Z k / m) (0.58 dt_crit for Z = 6);
   take dt = 0.1 to 0.2 dt_crit. Returns 0 with no disks or no stiffness. */
DEM_FN double dem_critical_dt(const dem_system *s) {
    const dem_params *q;
    double k, dt = HUGE_VAL;
    int i;
    if (dem__check_views(s) || s->p.n == 0) return 0;
    q = &s->prm;
    k = q->contact_kn;
    if (q->contact_kt > k) k = q->contact_kt;
    if (q->bond_kn > k) k = q->bond_kn;
    if (q->bond_ks > k) k = q->bond_ks;
    if (!(k > 0) && !(q->bond_kb > 0)) return 0;
    for (i = 0; i < s->p.n; ++i) {
        double r = s->p.radius[i], a, b;
        a = k > 0 ? sqrt(s->p.mass[i] / k) : HUGE_VAL;
        b = sqrt(s->p.inertia[i] / (k * r * r + q->bond_kb));
        if (a < dt) dt = a;
        if (b < dt) dt = b;
    }
    return dt;
}

/* One velocity Verlet step of dt:
     v += dt/2 F/m;  x += dt v;  F = F(x, v);  v += dt/2 F/m
   (and the same for theta, omega, torque, I, and force-driven walls);
   velocity-driven walls and DEM_FIXED disks move at their own velocity.
   The Verlet list is rebuilt first, at the present positions, when some disk
   or wall would end the step more than skin/2 from where it was at the last
   rebuild. Statuses:
     DEM_ERR_BAD_PARAMS (s.prm changed to a bad value since dem_prepare:
       nothing changed), DEM_ERR_BAD_STEP, DEM_ERR_NO_WORK, DEM_ERR_CAPACITY (contact list full:
       nothing changed), DEM_ERR_BLOW_UP before moving (a disk or wall would
       move more than skin/2 in this step: nothing changed);
     after moving (the step is taken, the state kept for inspection):
       DEM_ERR_NON_FINITE (a position or velocity is NaN or infinite),
       DEM_ERR_BLOW_UP (an overlap beyond the smaller radius),
       DEM_ERR_CAPACITY (more bonds broke than broken_list holds; all are
       marked broken and counted in n_broken, the state is consistent). */
DEM_FN int dem_step(dem_system *s, double dt) {
    dem_particles *p;
    dem__work wk;
    int n, i, k, st, rot;
    double h, maxd = 0, maxstep = 0, half;
    int bad = 0;
    if ((st = dem__check_views(s)) != DEM_OK) return st;
    /* parameters may change between steps: O(1) to check, and a bad one must not run */
    if ((st = dem__check_params(&s->prm)) != DEM_OK) return st;
    if (!(dt > 0) || !dem__finite(dt)) return DEM_ERR_BAD_STEP;
    if (!dem__ok_work(s)) return DEM_ERR_NO_WORK;
    p = &s->p; n = p->n; h = 0.5 * dt; half = 0.5 * s->prm.skin; rot = s->prm.rotation;
    wk = dem__layout(s);
    /* predicted displacements, without writing anything */
    for (i = 0; i < n; ++i) {
        double vx = p->vx[i], vy = p->vy[i], ex, ey, d2;
        if (dem__flag(p, i) == DEM_FREE) { vx += h * p->fx[i] / p->mass[i]; vy += h * p->fy[i] / p->mass[i]; }
        d2 = dt * dt * (vx * vx + vy * vy);
        if (d2 > maxstep) maxstep = d2;
        bad |= d2 != d2;
        ex = p->x[i] + dt * vx - wk.xref[i]; ey = p->y[i] + dt * vy - wk.yref[i];
        d2 = ex * ex + ey * ey;
        if (d2 > maxd) maxd = d2;
        bad |= d2 != d2;
    }
    for (k = 0; k < s->w.n; ++k) {
        double vx = s->w.vx[k], vy = s->w.vy[k], ex, ey, d2;
        if (dem__wmode(&s->w, k) == DEM_WALL_FORCE) {
            vx += h * (s->w.fext_x[k] + s->w.fx[k]) / s->w.mass[k];
            vy += h * (s->w.fext_y[k] + s->w.fy[k]) / s->w.mass[k];
        }
        d2 = dt * dt * (vx * vx + vy * vy);
        if (d2 > maxstep) maxstep = d2;
        bad |= d2 != d2;
        ex = s->w.px[k] + dt * vx - wk.wref[2 * k]; ey = s->w.py[k] + dt * vy - wk.wref[2 * k + 1];
        d2 = ex * ex + ey * ey;
        if (d2 > maxd) maxd = d2;
        bad |= d2 != d2;
    }
    if (bad) return DEM_ERR_NON_FINITE;
    if (maxstep > half * half) return DEM_ERR_BLOW_UP;
    if (maxd > half * half && (st = dem__rebuild(s)) != DEM_OK) return st;
    /* first half kick and drift */
    for (i = 0; i < n; ++i) {
        if (dem__flag(p, i) == DEM_FREE) {
            p->vx[i] += (dem_real)(h * p->fx[i] / p->mass[i]);
            p->vy[i] += (dem_real)(h * p->fy[i] / p->mass[i]);
            if (rot) p->omega[i] += (dem_real)(h * p->torque[i] / p->inertia[i]);
        }
        p->x[i] += (dem_real)(dt * p->vx[i]);
        p->y[i] += (dem_real)(dt * p->vy[i]);
        if (rot) p->theta[i] += (dem_real)(dt * p->omega[i]);
    }
    for (k = 0; k < s->w.n; ++k) {
        if (dem__wmode(&s->w, k) == DEM_WALL_FORCE) {
            s->w.vx[k] += (dem_real)(h * (s->w.fext_x[k] + s->w.fx[k]) / s->w.mass[k]);
            s->w.vy[k] += (dem_real)(h * (s->w.fext_y[k] + s->w.fy[k]) / s->w.mass[k]);
        }
        s->w.px[k] += (dem_real)(dt * s->w.vx[k]);
        s->w.py[k] += (dem_real)(dt * s->w.vy[k]);
    }
    st = dem__forces(s, dt);
    /* second half kick, and the blow-up watch */
    for (i = 0; i < n; ++i) {
        if (dem__flag(p, i) == DEM_FREE) {
            p->vx[i] += (dem_real)(h * p->fx[i] / p->mass[i]);
            p->vy[i] += (dem_real)(h * p->fy[i] / p->mass[i]);
            if (rot) p->omega[i] += (dem_real)(h * p->torque[i] / p->inertia[i]);
        }
        if (!dem__finite((double)p->x[i] + p->y[i] + p->vx[i] + p->vy[i] + p->omega[i] + p->theta[i]))
            st = DEM_ERR_NON_FINITE;
    }
    for (k = 0; k < s->w.n; ++k) {
        if (dem__wmode(&s->w, k) == DEM_WALL_FORCE) {
            s->w.vx[k] += (dem_real)(h * (s->w.fext_x[k] + s->w.fx[k]) / s->w.mass[k]);
            s->w.vy[k] += (dem_real)(h * (s->w.fext_y[k] + s->w.fy[k]) / s->w.mass[k]);
        }
        if (!dem__finite((double)s->w.px[k] + s->w.py[k] + s->w.vx[k] + s->w.vy[k]))
            st = DEM_ERR_NON_FINITE;
    }
    s->t += dt;
    return st;
}

/* ---- energy and momentum (diagnostics) ------------------------------------------- */

typedef struct dem_energy {
    double kinetic;          /* sum m v^2 / 2, J */
    double rotational;       /* sum I omega^2 / 2 */
    double bond;             /* springs of the intact bonds */
    double contact;          /* kn overlap^2 / 2 + kt ut^2 / 2 over touching pairs */
    double total;
    double px, py;           /* linear momentum of the disks, kg m/s */
    double lz;               /* angular momentum about the origin, sum m (x vy - y vx) + I omega */
} dem_energy;

DEM_FN int dem_energies(const dem_system *s, dem_energy *e) {
    const dem_particles *p = &s->p;
    int i, k;
    if (dem__check_views(s) || !e) return DEM_ERR_INVALID_ARGUMENT;
    memset(e, 0, sizeof *e);
    for (i = 0; i < p->n; ++i) {
        double m = p->mass[i], vx = p->vx[i], vy = p->vy[i];
        e->kinetic += 0.5 * m * (vx * vx + vy * vy);
        e->rotational += 0.5 * p->inertia[i] * p->omega[i] * p->omega[i];
        e->px += m * vx; e->py += m * vy;
        e->lz += m * ((double)p->x[i] * vy - (double)p->y[i] * vx) + p->inertia[i] * p->omega[i];
    }
    for (k = 0; k < s->b.n; ++k) {
        dem_bond_state b;
        if (s->b.broken[k]) continue;
        dem__bond_eval(s, k, &b);
        e->bond += b.energy;
    }
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k];
        double ov;
        if (c >= 0 && s->c.bond[k] >= 0 && !s->b.broken[s->c.bond[k]]) continue;
        if (c < 0) {
            int w = -1 - c;
            ov = p->radius[a] - (((double)p->x[a] - s->w.px[w]) * s->w.nx[w] + ((double)p->y[a] - s->w.py[w]) * s->w.ny[w]);
        } else {
            double dx = (double)p->x[c] - p->x[a], dy = (double)p->y[c] - p->y[a];
            ov = (double)p->radius[a] + p->radius[c] - sqrt(dx * dx + dy * dy);
        }
        if (ov > 0)
            e->contact += 0.5 * s->prm.contact_kn * ov * ov + 0.5 * s->prm.contact_kt * s->c.ut[k] * s->c.ut[k];
    }
    e->total = e->kinetic + e->rotational + e->bond + e->contact;
    return DEM_OK;
}

/* ---- a random dense packing of polydisperse disks ---------------------------------- */

/* Random sequential insertion, then DEM compression with this header's own
   integrator: n disks with radii uniform in [r_min, r_max] are dropped at
   random, without overlap, into a box of packing fraction 0.25 (far below
   the 0.547 at which insertion jams, so it always succeeds); four
   frictionless walls then close in, servo-controlled: at 0.01 r_mean per
   time unit sqrt(m_mean / kn) while the mean wall pressure P is low, at
   (1 - P / P*) of that speed as it nears the target P* = 1e-3 kn (overlaps
   ~1e-3 r), backing off above it; local damping 0.3. It stops when P is
   within 5% of P* and the kinetic energy is below 1e-10 n kn r_mean^2. The
   result is a jammed, frictionless, isotropic packing
   (area fraction near 0.84, the 2D random close packing), overlapping by
   about 1e-3 r_mean. Deterministic for a given seed (SplitMix64, no global
   state). The insertion is O(n^2) (brute-force overlap tests), the
   compression O(n) per step over O(sqrt(n)) steps' worth of wall travel
   (here 0.8 s for 300 disks, 9 s for 1000, 44 s for 3000). The disks'
   density (1 kg/m^3), stiffness and damping inside are the packer's own. */
typedef struct dem_pack_spec {
    int n;                  /* disks, >= 1 */
    double r_min, r_max;    /* radius range, 0 < r_min <= r_max */
    double aspect;          /* width / height of the box, > 0 */
    unsigned long long seed;
} dem_pack_spec;

DEM_FN size_t dem__pack_cap(int n) { return 6 * (size_t)(n > 0 ? n : 0) + 64; }

/* Scratch the packer needs (counts of dem_real and of int). */
DEM_FN size_t dem_pack_work_reals(int n) {
    size_t cap = dem__pack_cap(n);
    return 9 * (size_t)(n > 0 ? n : 0) + 4 * 12 + cap + dem_work_reals(n, 0, 4, (int)cap);
}
DEM_FN size_t dem_pack_work_ints(int n) {
    size_t cap = dem__pack_cap(n);
    return 3 * cap + dem_work_ints(n, 0, 4, (int)cap);
}

DEM_FN double dem__splitmix(unsigned long long *s) {
    unsigned long long z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0); /* [0, 1) */
}

/* Writes centres x, y and radii r (n each) and the final box
   [box[0], box[2]] x [box[1], box[3]] (the walls' lines). Statuses:
   DEM_ERR_INVALID_ARGUMENT (bad spec or null pointer), DEM_ERR_CAPACITY
   (the internal contact list of 6n + 64 overflowed; nothing useful written),
   DEM_ERR_BLOW_UP / DEM_ERR_NON_FINITE (never expected). */
DEM_FN int dem_random_pack(const dem_pack_spec *spec, dem_real *x, dem_real *y, dem_real *r,
                           dem_real *rwork, int *iwork, double box[4]) {
    dem_system s;
    unsigned long long seed;
    int n, i, k, st = DEM_OK, cap, relax = 0;
    double rm, area = 0, W, H, dt, mmean = 0, v, target, perim;
    dem_real *q;
    int *iq;
    if (!spec || !x || !y || !r || !rwork || !iwork || !box) return DEM_ERR_INVALID_ARGUMENT;
    n = spec->n;
    if (n < 1 || !(spec->r_min > 0) || !(spec->r_max >= spec->r_min) || !dem__finite(spec->r_max) ||
        !(spec->aspect > 0) || !dem__finite(spec->aspect))
        return DEM_ERR_INVALID_ARGUMENT;
    cap = (int)dem__pack_cap(n);
    seed = spec->seed;
    for (i = 0; i < n; ++i) {
        r[i] = (dem_real)(spec->r_min + (spec->r_max - spec->r_min) * dem__splitmix(&seed));
        area += DEM__PI * (double)r[i] * r[i];
    }
    rm = 0.5 * (spec->r_min + spec->r_max);
    W = sqrt(area / 0.25 * spec->aspect);
    H = area / 0.25 / W;
    if (W < 2.5 * spec->r_max) W = 2.5 * spec->r_max;
    if (H < 2.5 * spec->r_max) H = 2.5 * spec->r_max;
    for (i = 0; i < n; ++i) { /* random sequential insertion */
        int tries, ok = 0;
        for (tries = 0; tries < 100000 && !ok; ++tries) {
            double ri = r[i], xi = ri + (W - 2 * ri) * dem__splitmix(&seed), yi = ri + (H - 2 * ri) * dem__splitmix(&seed);
            int j;
            ok = 1;
            for (j = 0; j < i && ok; ++j) {
                double dx = xi - x[j], dy = yi - y[j], c = ri + r[j];
                if (dx * dx + dy * dy < c * c) ok = 0;
            }
            if (ok) { x[i] = (dem_real)xi; y[i] = (dem_real)yi; }
        }
        if (!ok) return DEM_ERR_CAPACITY;
    }
    /* the DEM system, carved from the work buffers */
    s = dem_default_system();
    q = rwork; iq = iwork;
    s.p.n = n; s.p.x = x; s.p.y = y; s.p.radius = r;
    s.p.vx = q; q += n; s.p.vy = q; q += n; s.p.theta = q; q += n; s.p.omega = q; q += n;
    s.p.fx = q; q += n; s.p.fy = q; q += n; s.p.torque = q; q += n;
    { dem_real *m = q; q += n; dem_real *in = q; q += n;
      for (i = 0; i < n; ++i) {
          m[i] = (dem_real)(DEM__PI * (double)r[i] * r[i]);
          in[i] = dem_disk_inertia(m[i], r[i]);
          mmean += m[i] / n;
          s.p.vx[i] = s.p.vy[i] = s.p.theta[i] = s.p.omega[i] = 0;
      }
      s.p.mass = m; s.p.inertia = in; }
    {
        dem_real *px = q, *py = q + 4, *nx = q + 8, *ny = q + 12, *vx = q + 16, *vy = q + 20,
                 *fx = q + 24, *fy = q + 28;
        q += 48;
        px[0] = 0; py[0] = 0; nx[0] = 0; ny[0] = 1;                 /* floor */
        px[1] = 0; py[1] = (dem_real)H; nx[1] = 0; ny[1] = -1;      /* roof */
        px[2] = 0; py[2] = 0; nx[2] = 1; ny[2] = 0;                 /* left */
        px[3] = (dem_real)W; py[3] = 0; nx[3] = -1; ny[3] = 0;      /* right */
        s.w.n = 4; s.w.px = px; s.w.py = py; s.w.nx = nx; s.w.ny = ny; s.w.vx = vx; s.w.vy = vy;
        s.w.fx = fx; s.w.fy = fy;
        for (k = 0; k < 4; ++k) { vx[k] = vy[k] = fx[k] = fy[k] = 0; }
    }
    s.c.cap = cap; s.c.n = 0;
    s.c.ut = q; q += cap;
    s.c.i = iq; iq += cap; s.c.j = iq; iq += cap; s.c.bond = iq; iq += cap;
    s.iwork = iq; s.rwork = q;
    s.prm.contact_kn = mmean; s.prm.contact_kt = 0; s.prm.friction = 0; s.prm.wall_friction = 0;
    s.prm.restitution = 0.5; s.prm.local_damping = 0.3; s.prm.bond_kn = 0; s.prm.bond_ks = 0;
    s.prm.skin = 0.2 * spec->r_min;
    dt = 0.1 * dem_critical_dt(&s);
    v = 0.01 * rm;
    target = 1e-3 * s.prm.contact_kn;
    if ((st = dem_prepare(&s)) != DEM_OK) return st;
    for (k = 0; k < 4000000 && st == DEM_OK; ++k) {
        double wgap = s.w.px[3] - s.w.px[2], hgap = s.w.py[1] - s.w.py[0], pr, u;
        perim = 2 * (wgap + hgap);
        pr = (fabs((double)s.w.fy[0]) + fabs((double)s.w.fy[1]) + fabs((double)s.w.fx[2]) + fabs((double)s.w.fx[3])) / perim;
        /* servo: full speed while loose, slowing as the pressure nears the target,
           backing off above it */
        u = 1 - pr / target;
        if (u > 1) u = 1;
        if (u < -1) u = -1;
        s.w.vy[0] = (dem_real)(u * v * hgap / (wgap + hgap)); s.w.vy[1] = -s.w.vy[0];
        s.w.vx[2] = (dem_real)(u * v * wgap / (wgap + hgap)); s.w.vx[3] = -s.w.vx[2];
        if (k % 1000 == 0 && fabs(u) < 0.05) { /* at the target pressure and at rest: done */
            double ke = 0;
            for (i = 0; i < n; ++i) ke += 0.5 * s.p.mass[i] * ((double)s.p.vx[i] * s.p.vx[i] + (double)s.p.vy[i] * s.p.vy[i]);
            if (ke < 1e-10 * n * s.prm.contact_kn * rm * rm) { relax = 1; break; }
        }
        st = dem_step(&s, dt);
    }
    if (st == DEM_OK && !relax) st = DEM_ERR_BLOW_UP; /* never settled (not expected) */
    box[0] = s.w.px[2]; box[1] = s.w.py[0]; box[2] = s.w.px[3]; box[3] = s.w.py[1];
    return st;
}

#endif /* DEM_H */
