/* lbm.h - D2Q9 lattice Boltzmann gas for coaldiff, header-only C99.

   WHAT IT MODELS
   The gas released from breaking coal as a weakly compressible, isothermal
   fluid on a D2Q9 lattice (naming as Krueger et al., The Lattice Boltzmann
   Method: Principles and Practice, 2017). Everything is in lattice units:
   dx = dt = 1, c_s^2 = 1/3, kinematic viscosity nu = c_s^2 (tau - 1/2),
   pressure p = c_s^2 rho. The populations f_i(x, t) move with the velocities
       i    0   1   2   3   4   5   6   7   8
       c_i (0,0)(1,0)(0,1)(-1,0)(0,-1)(1,1)(-1,1)(-1,-1)(1,-1)
       w_i 4/9 1/9 1/9 1/9  1/9  1/36 1/36 1/36  1/36
   and obey the lattice Boltzmann equation with a body force F (a force density)
       f_i(x + c_i, t + 1) = f_i + Omega_i(f) + (1 - omega_k/2) S_i        (Krueger 6.14)
       f_i^eq = w_i rho (1 + 3 c_i.u + (9/2)(c_i.u)^2 - (3/2) u.u)           (3.54)
       S_i    = w_i [3 (c_i - u) + 9 (c_i.u) c_i] . F       (Guo et al. 2002, Krueger 6.25)
       rho = sum_i f_i,   rho u = sum_i c_i f_i + F/2        (Guo's half-force correction)
   Collision Omega_i (lbm_grid.collision):
     LBM_BGK  Omega_i = -omega (f_i - f_i^eq), omega = 1/tau.
     LBM_TRT  two relaxation times (Ginzburg 2008, Krueger 10.7.2): the even part
              f_i^+ = (f_i + f_-i)/2 relaxes with omega+ = 1/tau (sets nu), the odd
              part f_i^- with omega- given by the magic parameter
              Lambda = (tau+ - 1/2)(tau- - 1/2) (lbm_grid.magic, default 1/4).
              Why TRT: with Lambda fixed, the steady solution depends on tau only
              through nu, so half-way bounce-back walls sit at the same place for
              every viscosity (BGK's wall moves with tau; Lambda = 3/16 puts a
              Poiseuille wall exactly half-way). Near tau = 1/2 neither is
              stable in general: on a uniform flow at U = 0.2 with a broadband
              perturbation, tau = 1/2 + 1e-6, BGK fails while TRT (Lambda = 1/4)
              runs 3000 steps (tests/test_lbm.c), but on a Taylor-Green vortex
              advected at Ma 0.17 TRT fails at step 2682 and BGK runs on
              (tests/test_extremes_mech.c); both return a status. The forcing
              term is split the same way: S^+ with (1 - omega+/2), S^- with
              (1 - omega-/2). BGK is run as TRT with omega- = omega+.
   The stored state f (lbm_grid.f) is the post-collision population of the
   last step; a step pulls f_i(x - c_i), collides and writes f_next ("pull",
   fused stream-and-collide, Krueger 13.3.2), then swaps the two buffers.

   BOUNDARIES
   - Cell types (lbm_grid.type, one unsigned char per cell, NULL: all fluid):
       LBM_FLUID        an ordinary fluid cell
       LBM_SOLID        a resting obstacle: half-way bounce-back, the wall lies
                        half-way between the solid and the fluid cell centres
                        (Krueger 5.3.3): f_-i(x, t+1) = f_i*(x, t)
       LBM_MOVING_WALL  bounce-back with the wall velocity u_w = lbm_grid.u_wall:
                        f_-i(x, t+1) = f_i*(x, t) - 6 w_i rho_w c_i.u_w (Krueger 5.26),
                        rho_w = lbm_grid.rho_wall (default 1; a constant, so that
                        the step stays local). One velocity per wall: label the
                        wall cells (lbm_grid.obstacle[c] = k, below) and give
                        obstacle_ux[k], obstacle_uy[k]; unlabelled moving cells
                        keep u_wall.
       LBM_POROUS       a fluid cell of a porous medium of permeability K: a
                        Brinkman-type drag F_d = -rho (nu/K) u added to Guo's force
                        (not partial bounce-back), with u solved implicitly,
                        u = (j + F/2)/(rho (1 + sigma/2)), sigma = nu/K =
                        lbm_grid.sigma[c] (or sigma_all), 0 <= sigma < 2. So
                        nu lap u - sigma u + F/rho = 0 (Brinkman) holds in the
                        porous region and Navier-Stokes beside it, one model;
                        Darcy's u = F K/(rho nu) deep inside. Porous cells take
                        the per-cell (slower, unvectorised) path of the step.
       LBM_PARTIAL      a cell partly covered by a moving disk (set by lbm_psm_map
                        from the disks' geometry): the partially saturated method
                        of Noble and Torczynski (1998), below; the step returns
                        the force and torque on every disk in the caller's arrays
                        (lbm_disks.fx, fy, torque).
     The force the fluid exerts on all solid and moving-wall cells together, by
     momentum exchange (Krueger 11.2), is left in lbm_grid.wall_force after
     each step.
   - Obstacles one by one: an optional label per cell, lbm_grid.obstacle[c] = k in
     [0, n_obstacles) on the LBM_SOLID / LBM_MOVING_WALL cells of obstacle k, -1
     elsewhere. lbm_obstacle_forces() returns the force on every obstacle (and the
     torque about a point per obstacle) by the half-way bounce-back momentum
     exchange of Ladd (1994), wall-velocity term included,
         F_k = sum over links x -> x + c_i into obstacle k of
               c_i (2 f_i*(x) - 6 w_i rho_w c_i.u_w),
     from the current state: the momentum the next step exchanges, so with every
     wall cell labelled the F_k add up to the wall_force that step reports.
     (Steady flows past staircase obstacles can keep a period-2 wiggle of ~1e-5
     relative in this force; average two consecutive steps.)
   - x and y are each periodic, or their two edges are boundary lines of fluid
     nodes: the columns x = 0 (lbm_grid.left) and x = nx - 1 (lbm_grid.right), or
     the rows y = 0 (lbm_grid.bottom) and y = ny - 1 (lbm_grid.top), not both
     pairs at once (non-periodic y edges need periodic x edges: no corners), with
     nx (ny) >= 3. Put rows (columns) of LBM_SOLID cells for walls. An edge's three
     unknown populations (coming from outside) are set by
       LBM_EDGE_VELOCITY  Zou-He (1997) with a given velocity: on x edges ux per
                          row from ux_profile[y] or ux, and uy; on y edges uy per
                          column from uy_profile[x] or uy, and ux
       LBM_EDGE_PRESSURE  Zou-He with a given density rho (pressure c_s^2 rho),
                          tangential velocity (uy on x edges, ux on y edges); a
                          y edge is run as the x edge of the transposed lattice
       LBM_EDGE_OUTFLOW   open outflow: the unknowns are copied from the
                          neighbouring column / row (zero normal gradient; next
                          to a solid cell, bounced back). It fixes no pressure level:
                          pair it with a pressure edge or a body force, not with
                          a velocity inlet alone (the density then drifts).
     Zou-He here assumes no body force on the edge column (with F the edge
     velocity is off by F/(2 rho)). Corner nodes next to solid rows (columns) are treated
     like the others (Zou-He overrides what bounce-back gave).
   - Mass bookkeeping: every step adds to lbm_grid.outflow[0] / [1] the net
     mass that left through the left / right edge, to outflow_y[0] / [1] that
     through the bottom / top edge (what streamed out minus what the boundary
     condition let in), so
         mass(t) = mass(0) + added - outflow[0] - outflow[1] - outflow_y[0] - outflow_y[1]
     holds to round-off (moving walls with a wall-normal velocity excepted).
     lbm_mass() is a compensated (Neumaier) sum, exact to ~1 rounding of the
     total on any grid (a plain sum drifts ~1e-10 relative over 1e7 populations).

   MOVING DISKS: PARTIALLY SATURATED METHOD (Noble and Torczynski 1998)
   lbm_psm_map() computes, for every cell, the fraction eps of its unit square
   covered by a disk (exact 0 / 1 away from the rim, 8 x 8 sub-samples on it;
   the fractions of a disk sum to pi R^2 to ~1e-3) and marks those cells
   LBM_PARTIAL. Their collision is
       f_i <- f_i + (1 - B) [BGK/TRT collision with Guo's force] + B Omega_i^s,
       Omega_i^s = f_-i - f_-i^eq(rho, u) + f_i^eq(rho, u_s) - f_i,
       B = eps (tau - 1/2) / ((1 - eps) + (tau - 1/2)),
   u_s = v + omega x (x - X) the disk's velocity at the cell centre. The disk
   receives F = -sum_cells B sum_i Omega_i^s c_i and the torque of those cell
   forces about its centre, so fluid + disks conserve momentum exactly (the
   host integrates the disks; tests/test_lbm.c settles one). The PSM conserves
   the mass of every cell. Accuracy (tests): drag of a square array of
   cylinders (solid fraction 0.05, tau = 1) against Sangani and Acrivos (1982)
   -21 %, -9.4 %, -6.9 % at R = 2, 4, 6 cells: the hydrodynamic radius lies
   inside the geometric one by a tau-dependent fraction of a cell (first order
   in 1/R), so resolve a disk by >= ~10 cells across for a few per cent. The
   velocity lbm_moments() reports in LBM_PARTIAL cells ignores the solid term.
   lbm_psm_map clears the previous marks in one pass over the grid, then visits
   only each disk's bounding box (sub-centres counted row by row, one square
   root per sub-row of a row of cells): ~1.7 us per disk of radius ~5 cells,
   ~0.5 us at radius 2 (bench/bench_lbm.c; 2.4 and 3.1 times faster than the
   8 x 8 tests per cell, the same fractions).

   THE FAST KERNEL
   Interior cells whose eight neighbours are fluid (the whole row between
   non-fluid cells) run a branch-free kernel over blocks of LBM__BLOCK (16)
   cells with restrict pointers and a fixed trip count, the stability flags
   checked in a loop of their own, so that gcc -O2 vectorises it (SSE2: 2
   doubles or 4 floats); without a body force a variant drops the forcing terms
   (~110 instead of ~130 flops per update). Results are bitwise those of the
   general path (same arithmetic; the zero terms dropped are exact zeros).
   Porous and partially covered cells whose eight neighbours all carry fluid
   gather their populations directly (no bounce-back or edge tests); only
   cells next to walls or on an edge take the general per-direction path.

   STABILITY
   tau <= 1/2 (zero or negative viscosity) is refused (LBM_ERR_BAD_TAU). A step
   in which some fluid cell gathers a density <= 0 fails with LBM_ERR_UNSTABLE,
   one whose moments are NaN or infinite with LBM_ERR_NON_FINITE; a failed step
   leaves f (the state) and the counters as they were (f_next is scratch).
   Accuracy needs a small Mach number Ma = max|u|/c_s (errors ~ Ma^2; keep
   Ma < ~0.1-0.3), reported by lbm_get_stats() with tau and nu.

   MASS SOURCES
   lbm_add_mass() adds an amount dm at a cell as the rest equilibrium
   w_i dm (f_0 takes dm minus the sum of the other eight, so the nine
   increments sum to dm in the floating type): the added gas carries no
   momentum (it is released at rest; the cell's velocity drops by dm/rho),
   NOT the equilibrium at the local velocity. Collision conserves mass without
   the bias of the rounded weights (f_0^eq = rho - sum of the other eight), so
   a closed box keeps mass(0) + added to ~1e-14 relative over thousands of steps.

   ACCURACY (measured in tests/test_lbm.c)
   Poiseuille (Guo force, bounce-back): L2 error second order (observed 2.00);
   BGK's depends on tau, TRT's (Lambda = 1/4) does not, Lambda = 3/16 is exact.
   Taylor-Green decay: viscosity within 4e-4 of (tau - 1/2)/3 at N = 96.
   Couette with a moving wall: exact to ~1e-14. Pressure-driven channel
   (Zou-He density edges): the local gradient is the imposed one to 2e-5, the
   profile below Poiseuille by 1.9 %, 0.47 %, 0.10 % at H = 8, 16, 32 (second
   order; TRT with Lambda = 3/16 is exact only for force-driven flow; the test
   checks H = 16). Brinkman channel: second order (observed 1.99).
   y edges: the channel run along y equals the x channel transposed to 1e-12
   of u_max (2e-14 for velocity inlet / pressure outlet and for the open
   outflow, 9e-13 for the slow pressure / pressure channel).
   Couette with two walls at -U and +U (labels): exact to 2e-15; the shear force
   on each wall rho nu 2U/H per length to 1e-6. Fixed obstacles (staircase
   bounce-back disk, TRT, lbm_obstacle_forces): Schaefer-Turek 2D-1 (Re = 20,
   reference c_D = 5.57953523384, c_L = 0.010618948146) with D = 10 cells and
   U_mean = 0.05: c_D = 5.762 (+3.3 %), c_L = 0.014; D = 20: c_D = 5.739
   (+2.9 %, not in the test: 30000 steps); D = 10 at U_mean = 0.025: 5.675
   (+1.7 %): the remaining error is compressibility (Ma^2) and the staircase.
   Square array of bounce-back disks (phi = 0.05, tau = 1) against Sangani and
   Acrivos: -8.6 %, -4.6 %, -4.5 % at R = 2, 4, 6 cells.

   UNITS
   With a physical cell size dx [m] and time step dt [s]:
       tau = 1/2 + 3 nu dt / dx^2      (lbm_tau_from_nu; inverse lbm_nu_from_tau)
       dt  = (tau - 1/2) dx^2 / (3 nu) (lbm_dt_from_tau)
       u_lattice = u dt/dx,  a_lattice = a dt^2/dx, F_lattice = F dt^2/(rho0 dx)
       with the lattice density rho = rho_physical / rho0.
   lbm_units_check(nu, dx, dt, u_max, mach_max, &units) reports the numbers
   that decide stability and accuracy before anything runs: tau, the lattice
   velocity of the scene's largest speed u_max and its Mach number
   u_lattice / c_s (c_s = 1/sqrt 3), and refuses a tau <= 1/2
   (LBM_ERR_BAD_TAU) or a Mach number above mach_max (LBM_ERR_MACH; errors
   grow as Ma^2, and tests/test_extremes_mech.c shows 1% + Ma^2/2 on a
   Taylor-Green vortex up to Ma 1).

   API, IN THE ORDER A USER CALLS IT
     lbm_population_reals(nx, ny)     reals of one buffer holding f and f_next
                                      (18 nx ny + 18 x 224 B of padding); lbm_cells = nx ny
     lbm_grid g = lbm_default_grid(); lbm_attach(&g, nx, ny, buffer, type)
                                      (or point g.f[i], g.f_next[i] yourself)
     set g.tau, g.collision, g.magic, g.force, g.u_wall, g.left, g.right (or
         g.bottom, g.top: y edges), g.sigma / g.sigma_all (porous cells),
         g.obstacle + g.n_obstacles (labels of wall cells), g.obstacle_ux / _uy
         (one velocity per labelled moving wall)
     lbm_init_uniform(&g, rho, ux, uy) or lbm_init_equilibrium(&g, rho[], ux[], uy[])
     lbm_check(&g, &where)            full validation (types, finiteness, edges)
     lbm_step(&g)                     one fused stream-collide step; swaps f/f_next
     lbm_add_mass(&g, n, cell[], dm[]) sources between steps (g.added counts them)
     lbm_psm_map(&g, &disks, type, frac, owner)  moving disks -> LBM_PARTIAL cells
                                      (type must be g.type; frac, owner: one per cell);
                                      again after the disks move; forces out of lbm_step
     lbm_obstacle_forces(&g, fx[], fy[], torque[], px[], py[])  force (torque
                                      about (px, py)[k]) on each labelled obstacle
     lbm_moments(&g, rho[], ux[], uy[]) macroscopic fields (rho u = sum c f* - F/2)
     lbm_mass(&g), lbm_get_stats(&g, &s) mass (compensated sum); max |u|, Mach
                                      number, tau, nu, rho range
     lbm_status_message(status)       text for any status
     lbm_tau_from_nu, lbm_nu_from_tau, lbm_dt_from_tau, lbm_to_lattice_velocity,
     lbm_to_lattice_accel             unit conversion
     lbm_units_check(nu, dx, dt, u_max, mach_max, &u)  tau and Mach of a scene, checked
     lbm_equilibrium(rho, ux, uy, feq[9])   the nine f_i^eq

   CONFIGURATION (define before including)
     LBM_REAL   floating type of the populations (default double). Budgets
                (outflow, added, wall_force, mass) are accumulated in double.
     LBM_FN     function attributes (default static inline)

   EXAMPLE (host code: the caller allocates)
     enum { NX = 64, NY = 34 };
     static double buf[(NX * NY) * 20];  (at least lbm_population_reals(NX, NY) reals)
     static unsigned char type[NX * NY];
     int x, t, st = LBM_OK;
     lbm_grid g = lbm_default_grid();
     for (x = 0; x < NX; ++x) type[x] = type[x + NX * (NY - 1)] = LBM_SOLID;
     lbm_attach(&g, NX, NY, buf, type);
     g.collision = LBM_TRT; g.tau = 0.8; g.force[0] = 1e-6;
     lbm_init_uniform(&g, 1.0, 0.0, 0.0);
     for (t = 0; t < 10000 && st == LBM_OK; ++t) st = lbm_step(&g);
     if (st) fprintf(stderr, "%s\n", lbm_status_message(st));

   NOT YET IN THIS HEADER (planned, see issue 5): edges on x and y at once
   (corners), Zou-He with a body force on the edge, a moving disk's
   fresh-fluid / covered-fluid mass handling in the PSM (the PSM conserves the
   fluid mass of the cells; a disk's own volume is not counted).

   LICENCE: MIT (see coaldiff.h for the full text).
*/
#ifndef LBM_H
#define LBM_H

#include <math.h>
#include <stddef.h>

#define LBM_VERSION_MAJOR 0
#define LBM_VERSION_MINOR 1

#ifndef LBM_REAL
#define LBM_REAL double
#endif
#ifndef LBM_FN
#define LBM_FN static inline
#endif
#if defined(__cplusplus)
#define LBM__RESTRICT __restrict
#else
#define LBM__RESTRICT restrict
#endif

typedef LBM_REAL lbm_real;

#define LBM__STATUS_LIST(X)                                                                  \
    X(LBM_OK, 0, "ok")                                                                       \
    X(LBM_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, bad size, cell index out of range or not a fluid cell)") \
    X(LBM_ERR_BAD_TAU, -2, "tau <= 1/2 (zero or negative viscosity), TRT magic parameter <= 0, or not finite; nothing was changed") \
    X(LBM_ERR_UNSTABLE, -3, "the step met a density <= 0 (the flow is unstable: lower the velocity, raise tau, or use LBM_TRT); the state is as before the step") \
    X(LBM_ERR_NON_FINITE, -4, "a population, density or velocity is NaN or infinite; the state is as before the step") \
    X(LBM_ERR_BAD_CELL_TYPE, -5, "a cell type is not LBM_FLUID, LBM_SOLID, LBM_MOVING_WALL, LBM_POROUS or LBM_PARTIAL, or a porous drag coefficient is not in [0, 2)")           \
    X(LBM_ERR_BAD_EDGE, -6, "bad edge: unknown kind, only one edge of a pair periodic, x and y edges both non-periodic, nx or ny < 3 with a non-periodic edge, a non-positive edge density or a bad edge velocity") \
    X(LBM_ERR_MACH, -7, "the scene's largest speed is above the Mach number asked for (lbm_units_check): take a smaller dt or a larger dx")

enum {
#define LBM__ENUM(name, value, text) name = value,
    LBM__STATUS_LIST(LBM__ENUM)
#undef LBM__ENUM
    LBM__STATUS_END
};

/* cell types */
enum { LBM_FLUID = 0, LBM_SOLID = 1, LBM_MOVING_WALL = 2, LBM_POROUS = 3, LBM_PARTIAL = 4 };

/* moving disks for the partially saturated method (lbm_psm_map, lbm_step); lattice
   units, the centre of cell (i, j) at (i, j) */
typedef struct lbm_disks {
    int n;                        /* number of disks */
    const double *x, *y, *r;      /* centres and radii */
    const double *vx, *vy, *omega;/* velocities and angular velocities (NULL: 0) */
    double *fx, *fy, *torque;     /* out: hydrodynamic force and torque on each disk in the
                                     last step (zeroed at the start of each step) */
} lbm_disks;
/* collision operators */
enum { LBM_BGK = 0, LBM_TRT = 1 };
/* kinds of edge (x and y) */
enum { LBM_EDGE_PERIODIC = 0, LBM_EDGE_VELOCITY = 1, LBM_EDGE_PRESSURE = 2, LBM_EDGE_OUTFLOW = 3 };

typedef struct lbm_edge {
    int kind;                     /* LBM_EDGE_* */
    lbm_real rho;                 /* PRESSURE: density on the edge column */
    lbm_real ux, uy;              /* VELOCITY: velocity; PRESSURE: uy (tangential) */
    const lbm_real *ux_profile;   /* VELOCITY, x edges: ux per row y (ny values); NULL: ux */
    const lbm_real *uy_profile;   /* VELOCITY, y edges: uy per column x (nx values); NULL: uy */
} lbm_edge;

typedef struct lbm_grid {
    int nx, ny;                   /* cells; cell index c = x + nx y */
    lbm_real *f[9];               /* state: post-collision populations, f[i][c] */
    lbm_real *f_next[9];          /* second buffer, written by lbm_step, then swapped */
    const unsigned char *type;    /* LBM_FLUID / SOLID / MOVING_WALL / POROUS / PARTIAL; NULL: all fluid */
    const lbm_real *sigma;        /* LBM_POROUS cells: Brinkman drag nu/K per cell; NULL: sigma_all */
    lbm_real sigma_all;           /* drag nu/K of every porous cell when sigma is NULL, in [0, 2) */
    int collision;                /* LBM_BGK or LBM_TRT */
    lbm_real tau;                 /* relaxation time, > 1/2; nu = (tau - 1/2)/3 */
    lbm_real magic;               /* TRT Lambda (default 1/4; 3/16: exact Poiseuille walls) */
    lbm_real force[2];            /* body force density (Fx, Fy), Guo's scheme */
    lbm_real u_wall[2];           /* velocity of LBM_MOVING_WALL cells */
    lbm_real rho_wall;            /* density in the moving-wall term (default 1) */
    lbm_edge left, right;         /* x = 0 and x = nx - 1 edges */
    lbm_edge bottom, top;         /* y = 0 and y = ny - 1 edges (default periodic; non-periodic
                                     y edges need periodic x edges) */
    /* labelled walls (optional): obstacles for lbm_obstacle_forces, one velocity per moving wall */
    const int *obstacle;          /* per cell: label k in [0, n_obstacles) of an LBM_SOLID or
                                     LBM_MOVING_WALL cell, -1 for none; NULL: no labels */
    int n_obstacles;              /* number of labels */
    const lbm_real *obstacle_ux, *obstacle_uy; /* per label: velocity of its LBM_MOVING_WALL cells
                                     (both NULL: u_wall for every moving wall cell) */
    /* partially saturated cells (LBM_PARTIAL), set by lbm_psm_map */
    const lbm_disks *disks;       /* the disks whose forces the step returns */
    const lbm_real *psm_frac;     /* solid fraction per cell, in [0, 1] */
    const int *psm_owner;         /* disk covering each LBM_PARTIAL cell */
    /* bookkeeping, in double, updated by successful steps and sources */
    double outflow[2];            /* net mass out through the left / right edge, cumulative */
    double outflow_y[2];          /* net mass out through the bottom / top edge, cumulative */
    double added;                 /* mass added by lbm_add_mass, cumulative */
    double wall_force[2];         /* force of the fluid on all solid cells, last step
                                     (per obstacle: lbm_obstacle_forces) */
    long steps;                   /* successful steps */
} lbm_grid;

typedef struct lbm_stats {
    double mass;                  /* sum of f over fluid cells */
    double rho_min, rho_max;      /* over fluid cells */
    double u_max;                 /* max |u| over fluid cells */
    double mach;                  /* u_max / c_s */
    double tau, nu;               /* relaxation time and viscosity (lattice units) */
} lbm_stats;

/* ---- status text ------------------------------------------------------------ */

LBM_FN const char *lbm_status_message(int status) {
    switch (status) {
#define LBM__CASE(name, value, text) case value: return #name ": " text;
        LBM__STATUS_LIST(LBM__CASE)
#undef LBM__CASE
    default: return "unknown lbm status";
    }
}

/* ---- lattice ------------------------------------------------------------------ */

#define LBM_CS2 (1.0 / 3.0)
/* lattice constants as functions (the header keeps no data objects) */
LBM_FN int lbm_cx(int i) { return (i == 1 || i == 5 || i == 8) ? 1 : (i == 3 || i == 6 || i == 7) ? -1 : 0; }
LBM_FN int lbm_cy(int i) { return (i == 2 || i == 5 || i == 6) ? 1 : (i == 4 || i == 7 || i == 8) ? -1 : 0; }
LBM_FN int lbm_opposite(int i) { return i == 0 ? 0 : (i <= 4 ? 1 + (i + 1) % 4 : 5 + (i - 3) % 4); }
LBM_FN lbm_real lbm_weight(int i) {
    return i == 0 ? (lbm_real)(4.0 / 9.0) : i <= 4 ? (lbm_real)(1.0 / 9.0) : (lbm_real)(1.0 / 36.0);
}

/* written out per direction (c_i.u with the zero and unit factors dropped: the
   same numbers as the loop over i with lbm_cx, lbm_cy, lbm_weight) */
#define LBM__EQ(i, W, CU) feq[i] = (W) * rho * (1 + 3 * (CU) + (lbm_real)4.5 * (CU) * (CU) - usq)
LBM_FN void lbm_equilibrium(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real *feq) {
    const lbm_real usq = (lbm_real)1.5 * (ux * ux + uy * uy), w1 = (lbm_real)(1.0 / 9.0), w5 = (lbm_real)(1.0 / 36.0);
    feq[0] = (lbm_real)(4.0 / 9.0) * rho * (1 - usq);
    LBM__EQ(1, w1, ux);
    LBM__EQ(2, w1, uy);
    LBM__EQ(3, w1, -ux);
    LBM__EQ(4, w1, -uy);
    LBM__EQ(5, w5, ux + uy);
    LBM__EQ(6, w5, -ux + uy);
    LBM__EQ(7, w5, -ux - uy);
    LBM__EQ(8, w5, ux - uy);
}
#undef LBM__EQ

/* ---- sizes and set-up ----------------------------------------------------------- */

LBM_FN size_t lbm_cells(int nx, int ny) {
    if (nx <= 0 || ny <= 0) return 0;
    if ((size_t)nx > ((size_t)-1) / 32 / (size_t)ny) return 0;
    return (size_t)nx * (size_t)ny;
}
/* lbm_attach places the 18 arrays this many reals apart: the cells plus a pad of
   224 bytes, so that the 18 streams of a step fall on different cache sets (with
   power-of-two grids they would otherwise all alias, 4K aliasing) */
LBM_FN size_t lbm__stride(int nx, int ny) {
    size_t n = lbm_cells(nx, ny);
    return n ? n + 224 / sizeof(lbm_real) : 0;
}
/* reals of one buffer holding both population buffers (f and f_next) as
   lbm_attach lays them out (18 nx ny plus padding); 0 if nx or ny is invalid */
LBM_FN size_t lbm_population_reals(int nx, int ny) { return 18 * lbm__stride(nx, ny); }

LBM_FN lbm_edge lbm__periodic_edge(void) {
    lbm_edge e;
    e.kind = LBM_EDGE_PERIODIC;
    e.rho = 1;
    e.ux = e.uy = 0;
    e.ux_profile = NULL;
    e.uy_profile = NULL;
    return e;
}

/* No cells; BGK, tau = 1, Lambda = 1/4, no force, resting walls, periodic x. */
LBM_FN lbm_grid lbm_default_grid(void) {
    lbm_grid g;
    int i;
    g.nx = g.ny = 0;
    for (i = 0; i < 9; ++i) g.f[i] = g.f_next[i] = NULL;
    g.type = NULL;
    g.sigma = NULL;
    g.sigma_all = 0;
    g.disks = NULL;
    g.psm_frac = NULL;
    g.psm_owner = NULL;
    g.collision = LBM_BGK;
    g.tau = 1;
    g.magic = (lbm_real)0.25;
    g.force[0] = g.force[1] = 0;
    g.u_wall[0] = g.u_wall[1] = 0;
    g.rho_wall = 1;
    g.left = g.right = g.bottom = g.top = lbm__periodic_edge();
    g.obstacle = NULL;
    g.n_obstacles = 0;
    g.obstacle_ux = g.obstacle_uy = NULL;
    g.outflow[0] = g.outflow[1] = 0;
    g.outflow_y[0] = g.outflow_y[1] = 0;
    g.added = 0;
    g.wall_force[0] = g.wall_force[1] = 0;
    g.steps = 0;
    return g;
}

/* Splits buffer (lbm_population_reals(nx, ny) reals) into f and f_next. */
LBM_FN int lbm_attach(lbm_grid *g, int nx, int ny, lbm_real *buffer, const unsigned char *type) {
    size_t n = lbm__stride(nx, ny);
    int i;
    if (!g || !buffer || n == 0) return LBM_ERR_INVALID_ARGUMENT;
    g->nx = nx;
    g->ny = ny;
    for (i = 0; i < 9; ++i) {
        g->f[i] = buffer + (size_t)i * n;
        g->f_next[i] = buffer + (size_t)(9 + i) * n;
    }
    g->type = type;
    return LBM_OK;
}

LBM_FN int lbm__finite(double v) { return v == v && v - v == 0; }
LBM_FN int lbm__type(const lbm_grid *g, size_t c) { return g->type ? (int)g->type[c] : LBM_FLUID; }
/* cells that carry fluid: plain and porous */
LBM_FN int lbm__fluidlike(int t) { return t == LBM_FLUID || t == LBM_POROUS || t == LBM_PARTIAL; }
LBM_FN lbm_real lbm__sigma(const lbm_grid *g, size_t c) { return g->sigma ? g->sigma[c] : g->sigma_all; }
LBM_FN int lbm__yperiodic(const lbm_grid *g) { return g->bottom.kind == LBM_EDGE_PERIODIC; }
/* label of cell c, -1 when none or out of range */
LBM_FN int lbm__label(const lbm_grid *g, size_t c) {
    int k = g->obstacle ? g->obstacle[c] : -1;
    return k >= 0 && k < g->n_obstacles ? k : -1;
}
/* velocity of the wall cell c (moving walls: per label when given, else u_wall) */
LBM_FN void lbm__wall_u(const lbm_grid *g, size_t c, lbm_real *ux, lbm_real *uy) {
    int k = g->obstacle_ux && g->obstacle_uy ? lbm__label(g, c) : -1;
    *ux = k >= 0 ? g->obstacle_ux[k] : g->u_wall[0];
    *uy = k >= 0 ? g->obstacle_uy[k] : g->u_wall[1];
}

LBM_FN int lbm__check_views(const lbm_grid *g) {
    int i;
    if (!g || lbm_cells(g->nx, g->ny) == 0) return LBM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < 9; ++i)
        if (!g->f[i] || !g->f_next[i]) return LBM_ERR_INVALID_ARGUMENT;
    return LBM_OK;
}

LBM_FN int lbm__check_params(const lbm_grid *g) {
    const lbm_edge *e[4];
    int k;
    if (!lbm__finite(g->tau) || !(g->tau > 0.5)) return LBM_ERR_BAD_TAU;
    if (g->collision != LBM_BGK && g->collision != LBM_TRT) return LBM_ERR_INVALID_ARGUMENT;
    if (g->collision == LBM_TRT && (!lbm__finite(g->magic) || !(g->magic > 0))) return LBM_ERR_BAD_TAU;
    if (!lbm__finite(g->force[0]) || !lbm__finite(g->force[1]) || !lbm__finite(g->u_wall[0]) ||
        !lbm__finite(g->u_wall[1]) || !lbm__finite(g->rho_wall))
        return LBM_ERR_NON_FINITE;
    if (g->n_obstacles < 0) return LBM_ERR_INVALID_ARGUMENT;
    e[0] = &g->left;
    e[1] = &g->right;
    e[2] = &g->bottom;
    e[3] = &g->top;
    if ((e[0]->kind == LBM_EDGE_PERIODIC) != (e[1]->kind == LBM_EDGE_PERIODIC)) return LBM_ERR_BAD_EDGE;
    if ((e[2]->kind == LBM_EDGE_PERIODIC) != (e[3]->kind == LBM_EDGE_PERIODIC)) return LBM_ERR_BAD_EDGE;
    if (e[0]->kind != LBM_EDGE_PERIODIC && e[2]->kind != LBM_EDGE_PERIODIC) return LBM_ERR_BAD_EDGE;
    for (k = 0; k < 4; ++k) {
        /* normal velocity, its profile and the tangential velocity of this edge */
        lbm_real un = k < 2 ? e[k]->ux : e[k]->uy, ut = k < 2 ? e[k]->uy : e[k]->ux;
        const lbm_real *prof = k < 2 ? e[k]->ux_profile : e[k]->uy_profile;
        if (e[k]->kind < LBM_EDGE_PERIODIC || e[k]->kind > LBM_EDGE_OUTFLOW) return LBM_ERR_BAD_EDGE;
        if (e[k]->kind != LBM_EDGE_PERIODIC && (k < 2 ? g->nx : g->ny) < 3) return LBM_ERR_BAD_EDGE;
        if (e[k]->kind == LBM_EDGE_PRESSURE && !(e[k]->rho > 0 && lbm__finite(e[k]->rho))) return LBM_ERR_BAD_EDGE;
        if (e[k]->kind == LBM_EDGE_VELOCITY && !lbm__finite(ut)) return LBM_ERR_BAD_EDGE;
        if (e[k]->kind == LBM_EDGE_VELOCITY && prof == NULL && !(fabs((double)un) < 1)) return LBM_ERR_BAD_EDGE;
    }
    return LBM_OK;
}

/* Full validation, one pass over the grid: views, parameters, cell types, finite
   populations and edge profiles. *where (may be NULL) gets the offending cell or -1. */
LBM_FN int lbm_check(const lbm_grid *g, long *where) {
    size_t n, c;
    int st, i, k;
    if (where) *where = -1;
    st = lbm__check_views(g);
    if (st) return st;
    st = lbm__check_params(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        int t = lbm__type(g, c);
        if (where) *where = (long)c;
        if (t != LBM_FLUID && t != LBM_SOLID && t != LBM_MOVING_WALL && t != LBM_POROUS && t != LBM_PARTIAL)
            return LBM_ERR_BAD_CELL_TYPE;
        if (t == LBM_PARTIAL && (!g->disks || !g->psm_frac || !g->psm_owner)) return LBM_ERR_INVALID_ARGUMENT;
        if (t == LBM_POROUS && !(lbm__sigma(g, c) >= 0 && lbm__sigma(g, c) < 2)) return LBM_ERR_BAD_CELL_TYPE;
        if (g->obstacle && !lbm__fluidlike(t) && (g->obstacle[c] < -1 || g->obstacle[c] >= g->n_obstacles))
            return LBM_ERR_INVALID_ARGUMENT;
        if (lbm__fluidlike(t))
            for (i = 0; i < 9; ++i)
                if (!lbm__finite((double)g->f[i][c])) return LBM_ERR_NON_FINITE;
    }
    for (k = 0; k < 4; ++k) {
        const lbm_edge *e = k == 0 ? &g->left : k == 1 ? &g->right : k == 2 ? &g->bottom : &g->top;
        const lbm_real *prof = k < 2 ? e->ux_profile : e->uy_profile;
        if (e->kind == LBM_EDGE_VELOCITY && prof) {
            int y, m = k < 2 ? g->ny : g->nx;
            for (y = 0; y < m; ++y) {
                if (where) *where = (long)y;
                if (!(fabs((double)prof[y]) < 1)) return LBM_ERR_BAD_EDGE;
            }
        }
    }
    if (g->obstacle_ux && g->obstacle_uy) {
        for (k = 0; k < g->n_obstacles; ++k) {
            if (where) *where = (long)k;
            if (!lbm__finite(g->obstacle_ux[k]) || !lbm__finite(g->obstacle_uy[k])) return LBM_ERR_NON_FINITE;
        }
    }
    if (where) *where = -1;
    return LBM_OK;
}

/* ---- initial state ----------------------------------------------------------- */

LBM_FN void lbm__set_cell(lbm_grid *g, size_t c, lbm_real rho, lbm_real ux, lbm_real uy) {
    lbm_real feq[9];
    int i;
    if (!lbm__fluidlike(lbm__type(g, c))) {
        for (i = 0; i < 9; ++i) g->f[i][c] = g->f_next[i][c] = 0;
        return;
    }
    lbm_equilibrium(rho, ux, uy, feq);
    for (i = 0; i < 9; ++i) {
        g->f[i][c] = feq[i];
        g->f_next[i][c] = 0;
    }
}

/* f = f^eq(rho, u) on fluid cells, 0 on solid cells (both buffers). rho, ux, uy:
   one value per cell (ux, uy may be NULL: 0). The forcing half-term is omitted
   at t = 0. */
LBM_FN int lbm_init_equilibrium(lbm_grid *g, const lbm_real *rho, const lbm_real *ux, const lbm_real *uy) {
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    if (!rho) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) lbm__set_cell(g, c, rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0);
    return LBM_OK;
}

LBM_FN int lbm_init_uniform(lbm_grid *g, lbm_real rho, lbm_real ux, lbm_real uy) {
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) lbm__set_cell(g, c, rho, ux, uy);
    return LBM_OK;
}

/* ---- collision ------------------------------------------------------------------ */

typedef struct lbm__coll {
    lbm_real wp, wm;   /* omega+, omega- */
    lbm_real ap, am;   /* 1 - omega+/2, 1 - omega-/2 (forcing factors) */
    lbm_real fx, fy;   /* force density */
} lbm__coll;

LBM_FN lbm__coll lbm__coll_make(const lbm_grid *g) {
    lbm__coll k;
    double wp = 1.0 / (double)g->tau, wm = wp;
    if (g->collision == LBM_TRT) wm = 1.0 / ((double)g->magic / ((double)g->tau - 0.5) + 0.5);
    k.wp = (lbm_real)wp;
    k.wm = (lbm_real)wm;
    k.ap = (lbm_real)(1 - 0.5 * wp);
    k.am = (lbm_real)(1 - 0.5 * wm);
    k.fx = g->force[0];
    k.fy = g->force[1];
    return k;
}

/* one pair (i, j = -i) with c_i = (CX, CY), weight W: TRT split into even / odd
   parts; uses the locals of LBM__COLLIDE (names ending in an underscore) */
#define LBM__PAIR(fi, fj, CX, CY, W)                                               \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_, cf_ = (CX) * fx_ + (CY) * fy_;     \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real sp_ = (W) * (9 * cu_ * cf_ - 3 * uf_);                            \
        lbm_real sm_ = (W) * 3 * cf_;                                              \
        lbm_real dp_ = ap_ * sp_ - wp_ * ((lbm_real)0.5 * ((fi) + (fj)) - eqp_);   \
        lbm_real dm_ = am_ * sm_ - wm_ * ((lbm_real)0.5 * ((fi) - (fj)) - eqm_);   \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
        ssp_ += sp_;                                                               \
    } while (0)
/* the same without a body force (F = 0): the same arithmetic minus the terms that are
   exactly zero then, so the results are the same numbers (for the fast kernel) */
#define LBM__PAIR_NF(fi, fj, CX, CY, W)                                            \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_;                                    \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real dp_ = wp_ * (eqp_ - (lbm_real)0.5 * ((fi) + (fj)));               \
        lbm_real dm_ = wm_ * (eqm_ - (lbm_real)0.5 * ((fi) - (fj)));               \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
    } while (0)

/* Collides f0..f8 (lvalues) in place; sets rho_out and usq_out = |u|^2. */
#define LBM__COLLIDE(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)          \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm, ap_ = (k).ap, am_ = (k).am;         \
        const lbm_real fx_ = (k).fx, fy_ = (k).fy;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, uf_, seq_, ssp_;                          \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = (jx_ + (lbm_real)0.5 * fx_) * inv_;                                      \
        uy_ = (jy_ + (lbm_real)0.5 * fy_) * inv_;                                      \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        uf_ = ux_ * fx_ + uy_ * fy_;                                                   \
        seq_ = 0;                                                                      \
        ssp_ = 0;                                                                      \
        LBM__PAIR(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                                \
        LBM__PAIR(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                                \
        LBM__PAIR(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                               \
        LBM__PAIR(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                              \
        /* rest: f_0^eq = rho - sum of the others, S_0 = -sum of the others, so that */ \
        /* mass is conserved without the bias of the rounded weights */                \
        f0 += ap_ * (-2 * ssp_) - wp_ * (f0 - (rho_ - 2 * seq_));                      \
    } while (0)

/* LBM__COLLIDE for F = 0 (k's force is ignored) */
#define LBM__COLLIDE_NF(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)       \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, seq_;                           \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = jx_ * inv_;                                                              \
        uy_ = jy_ * inv_;                                                              \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        seq_ = 0;                                                                      \
        LBM__PAIR_NF(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                             \
        LBM__PAIR_NF(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                             \
        LBM__PAIR_NF(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                            \
        LBM__PAIR_NF(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                           \
        f0 += wp_ * ((rho_ - 2 * seq_) - f0);                                          \
    } while (0)

/* ---- the step ------------------------------------------------------------------- */

#ifndef LBM__BLOCK
#define LBM__BLOCK 16
#endif

LBM_FN void lbm__psm(const lbm_grid *g, const lbm__coll *k, int x, int y, size_t c, lbm_real *f,
                     lbm_real *rho_out, lbm_real *usq_out);

typedef struct lbm__acc {
    double out[4], in[4];   /* mass streamed out / let in through left, right, bottom, top edge */
    double wf[2];           /* momentum given to solid cells */
    int neg, nonfinite, badcell;
} lbm__acc;

/* The fast kernel: cells j < n (n = LBM__BLOCK for the fixed-length version) whose
   populations are pulled from s0..s8 (already offset by -c_i) and written to d0..d8.
   Restrict-qualified parameters, no branches and a known trip count let compilers
   vectorise it (also gcc at -O2, whose "very cheap" cost model needs all three, and
   no int reduction over double compares: the density / finiteness flags are stored
   per cell and reduced in a second short loop; in double the mixed int / double
   reduction in the main loop kept gcc 12 -O2 scalar, 2.3 times slower). */
#define LBM__KERNEL_PARAMS                                                                \
    const lbm_real *LBM__RESTRICT s0, const lbm_real *LBM__RESTRICT s1,                   \
    const lbm_real *LBM__RESTRICT s2, const lbm_real *LBM__RESTRICT s3,                   \
    const lbm_real *LBM__RESTRICT s4, const lbm_real *LBM__RESTRICT s5,                   \
    const lbm_real *LBM__RESTRICT s6, const lbm_real *LBM__RESTRICT s7,                   \
    const lbm_real *LBM__RESTRICT s8, lbm_real *LBM__RESTRICT d0,                         \
    lbm_real *LBM__RESTRICT d1, lbm_real *LBM__RESTRICT d2, lbm_real *LBM__RESTRICT d3,   \
    lbm_real *LBM__RESTRICT d4, lbm_real *LBM__RESTRICT d5, lbm_real *LBM__RESTRICT d6,   \
    lbm_real *LBM__RESTRICT d7, lbm_real *LBM__RESTRICT d8, const lbm__coll *k
#define LBM__KERNEL_BODY(N, COLLIDE)                                                      \
    const lbm__coll kk = *k;                                                              \
    lbm_real rr[LBM__BLOCK], uu[LBM__BLOCK];                                              \
    int j, neg = 0, nonfinite = 0;                                                        \
    for (j = 0; j < (N); ++j) {                                                           \
        lbm_real f0 = s0[j], f1 = s1[j], f2 = s2[j], f3 = s3[j], f4 = s4[j];              \
        lbm_real f5 = s5[j], f6 = s6[j], f7 = s7[j], f8 = s8[j], rho, usq;                \
        COLLIDE(kk, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho, usq);                        \
        rr[j] = rho;                                                                      \
        uu[j] = usq;                                                                      \
        d0[j] = f0; d1[j] = f1; d2[j] = f2; d3[j] = f3; d4[j] = f4;                       \
        d5[j] = f5; d6[j] = f6; d7[j] = f7; d8[j] = f8;                                   \
    }                                                                                     \
    /* the stability flags in a loop of their own: an int reduction over floating  */     \
    /* compares in the loop above would keep gcc -O2 from vectorising it */               \
    for (j = 0; j < (N); ++j) {                                                           \
        neg |= !(rr[j] > 0);                                                              \
        nonfinite |= !(uu[j] <= (lbm_real)1e30);                                          \
    }                                                                                     \
    return neg | (nonfinite << 1)

LBM_FN int lbm__kernel_block(LBM__KERNEL_PARAMS) { LBM__KERNEL_BODY(LBM__BLOCK, LBM__COLLIDE); }
LBM_FN int lbm__kernel_n(LBM__KERNEL_PARAMS, int n) { LBM__KERNEL_BODY(n, LBM__COLLIDE); }
LBM_FN int lbm__kernel_block_nf(LBM__KERNEL_PARAMS) { LBM__KERNEL_BODY(LBM__BLOCK, LBM__COLLIDE_NF); }
LBM_FN int lbm__kernel_n_nf(LBM__KERNEL_PARAMS, int n) { LBM__KERNEL_BODY(n, LBM__COLLIDE_NF); }

/* Interior run [xa, xb) of row y whose cells and eight neighbours are all fluid.
   rm, r0, rp: first cell of rows y-1, y, y+1. */
#define LBM__RUN_ARGS                                                                     \
    s[0] + r0 + o, s[1] + r0 + o - 1, s[2] + rm + o, s[3] + r0 + o + 1, s[4] + rp + o,    \
        s[5] + rm + o - 1, s[6] + rm + o + 1, s[7] + rp + o + 1, s[8] + rp + o - 1,        \
        d[0] + r0 + o, d[1] + r0 + o, d[2] + r0 + o, d[3] + r0 + o, d[4] + r0 + o,         \
        d[5] + r0 + o, d[6] + r0 + o, d[7] + r0 + o, d[8] + r0 + o, k
LBM_FN void lbm__run_fast(const lbm_grid *g, const lbm__coll *k, size_t rm, size_t r0, size_t rp,
                          int xa, int xb, lbm__acc *a) {
    lbm_real *const *s = g->f, *const *d = g->f_next;
    int x = xa, fl = 0;
    size_t o;
    /* whole blocks; without a force, a remainder is done by one more block ending at
       xb, which computes some cells a second time (the same values: the step reads f,
       writes f_next), so that the vectorised fixed-length kernel does nearly all the
       work */
    if (k->fx == 0 && k->fy == 0) { /* no body force: the lighter kernel, same numbers */
        for (; x <= xb - LBM__BLOCK; x += LBM__BLOCK) {
            o = (size_t)x;
            fl |= lbm__kernel_block_nf(LBM__RUN_ARGS);
        }
        o = (size_t)(xb - LBM__BLOCK);
        if (x < xb && xb - xa >= LBM__BLOCK) fl |= lbm__kernel_block_nf(LBM__RUN_ARGS);
        o = (size_t)x;
        if (x < xb && xb - xa < LBM__BLOCK) fl |= lbm__kernel_n_nf(LBM__RUN_ARGS, xb - x);
    } else {
        for (; x <= xb - LBM__BLOCK; x += LBM__BLOCK) {
            o = (size_t)x;
            fl |= lbm__kernel_block(LBM__RUN_ARGS);
        }
        o = (size_t)x; /* (the overlapping last block measured slower here in float) */
        if (x < xb) fl |= lbm__kernel_n(LBM__RUN_ARGS, xb - x);
    }
    a->neg |= fl & 1;
    a->nonfinite |= fl >> 1;
}
#undef LBM__RUN_ARGS

/* Pulled value of population i at cell (x, y): streamed from x - c_i, or bounced
   back if that cell is solid (momentum exchange into a->wf). Returns 0 when the
   source lies outside a non-periodic edge (the boundary condition sets it). */
LBM_FN int lbm__pull(const lbm_grid *g, int x, int y, int i, lbm__acc *a, lbm_real *v) {
    int nx = g->nx, ny = g->ny, cx = lbm_cx(i), cy = lbm_cy(i), xs = x - cx, ys = y - cy, t;
    size_t s, c = (size_t)x + (size_t)nx * (size_t)y;
    if (xs < 0 || xs >= nx) {
        if (g->left.kind != LBM_EDGE_PERIODIC) return 0;
        xs = xs < 0 ? xs + nx : xs - nx;
    }
    if (ys < 0 || ys >= ny) {
        if (!lbm__yperiodic(g)) return 0;
        ys = ys < 0 ? ys + ny : ys - ny;
    }
    s = (size_t)xs + (size_t)nx * (size_t)ys;
    t = lbm__type(g, s);
    if (lbm__fluidlike(t)) {
        *v = g->f[i][s];
    } else {
        lbm_real back = g->f[lbm_opposite(i)][c], val = back;
        if (t == LBM_MOVING_WALL) {
            lbm_real wx, wy;
            lbm__wall_u(g, s, &wx, &wy);
            val += 6 * lbm_weight(i) * g->rho_wall * ((lbm_real)cx * wx + (lbm_real)cy * wy);
        }
        *v = val;
        if (a) {
            a->wf[0] -= (double)cx * ((double)back + (double)val);
            a->wf[1] -= (double)cy * ((double)back + (double)val);
        }
    }
    return 1;
}

/* Zou-He for the edge column; side 0: x = 0 (unknowns 1, 5, 8), 1: x = nx-1 (3, 6, 7). */
LBM_FN void lbm__zou_he(const lbm_edge *e, int side, int y, lbm_real *f) {
    lbm_real ux, uy = e->uy, rho, known = f[0] + f[2] + f[4], tr = (lbm_real)0.5 * (f[2] - f[4]);
    if (side == 0) {
        lbm_real out = known + 2 * (f[3] + f[6] + f[7]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            ux = e->ux_profile ? e->ux_profile[y] : e->ux;
            rho = out / (1 - ux);
        } else {
            rho = e->rho;
            ux = 1 - out / rho;
        }
        f[1] = f[3] + (lbm_real)(2.0 / 3.0) * rho * ux;
        f[5] = f[7] - tr + (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
        f[8] = f[6] + tr + (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
    } else {
        lbm_real out = known + 2 * (f[1] + f[5] + f[8]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            ux = e->ux_profile ? e->ux_profile[y] : e->ux;
            rho = out / (1 + ux);
        } else {
            rho = e->rho;
            ux = out / rho - 1;
        }
        f[3] = f[1] - (lbm_real)(2.0 / 3.0) * rho * ux;
        f[7] = f[5] + tr - (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
        f[6] = f[8] - tr - (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
    }
}

/* Zou-He on any edge; side 0..3: left, right, bottom, top; pos: the row (x edges) or
   column (y edges) of the cell. A y edge is the x edge of the transposed lattice
   (x <-> y swaps the directions 1 <-> 2, 3 <-> 4, 6 <-> 8). */
LBM_FN void lbm__zou_he_side(const lbm_edge *e, int side, int pos, lbm_real *f) {
    lbm_edge t;
    lbm_real ft[9];
    int i, P[9];
    for (i = 0; i < 9; ++i) P[i] = i == 1 ? 2 : i == 2 ? 1 : i == 3 ? 4 : i == 4 ? 3 : i == 6 ? 8 : i == 8 ? 6 : i;
    if (side < 2) {
        lbm__zou_he(e, side, pos, f);
        return;
    }
    t = *e;
    t.ux = e->kind == LBM_EDGE_VELOCITY && e->uy_profile ? e->uy_profile[pos] : e->uy;
    t.uy = e->ux;
    t.ux_profile = NULL;
    for (i = 0; i < 9; ++i) ft[i] = f[P[i]];
    lbm__zou_he(&t, side - 2, pos, ft);
    for (i = 0; i < 9; ++i) f[P[i]] = ft[i];
}

/* Collides the gathered populations f of fluid-like cell c = (x, y) of type t and
   writes them to f_next. */
LBM_FN void lbm__collide_cell(const lbm_grid *g, const lbm__coll *k, int x, int y, size_t c, int t, lbm_real *f,
                              lbm__acc *a) {
    lbm_real rho, usq;
    int i;
    if (t == LBM_PARTIAL) {
        lbm__psm(g, k, x, y, c, f, &rho, &usq);
    } else if (t == LBM_POROUS) {
        /* Brinkman drag F_d = -rho sigma u inside Guo's force; with u = (j + (F_b + F_d)/2)/rho
           solved for u: u = (j + F_b/2) / (rho (1 + sigma/2)) */
        lbm__coll kp = *k;
        lbm_real jx = 0, jy = 0, sg = lbm__sigma(g, c), den;
        for (i = 0; i < 9; ++i) {
            jx += (lbm_real)lbm_cx(i) * f[i];
            jy += (lbm_real)lbm_cy(i) * f[i];
        }
        if (!(sg >= 0 && sg < 2)) a->badcell = 1; /* no steady drag there: refused below */
        den = 1 + (lbm_real)0.5 * sg;
        kp.fx = k->fx - sg * (jx + (lbm_real)0.5 * k->fx) / den;
        kp.fy = k->fy - sg * (jy + (lbm_real)0.5 * k->fy) / den;
        LBM__COLLIDE(kp, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], rho, usq);
    } else {
        LBM__COLLIDE(*k, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], rho, usq);
    }
    a->neg |= !(rho > 0);
    a->nonfinite |= !(usq <= (lbm_real)1e30);
    for (i = 0; i < 9; ++i) g->f_next[i][c] = f[i];
}

/* A fluid-like cell (x, y), 0 < x < nx - 1, off any non-periodic edge, whose eight
   neighbours are all fluid-like (FLUID, POROUS, PARTIAL): plain gather, no bounce-back
   or edge tests (the same numbers as lbm__cell). rm, r0, rp: rows y-1, y, y+1. */
LBM_FN void lbm__cell_open(const lbm_grid *g, const lbm__coll *k, int x, int y, size_t rm, size_t r0, size_t rp,
                           lbm__acc *a) {
    lbm_real *const *s = g->f;
    lbm_real f[9];
    size_t o = (size_t)x;
    f[0] = s[0][r0 + o];
    f[1] = s[1][r0 + o - 1];
    f[2] = s[2][rm + o];
    f[3] = s[3][r0 + o + 1];
    f[4] = s[4][rp + o];
    f[5] = s[5][rm + o - 1];
    f[6] = s[6][rm + o + 1];
    f[7] = s[7][rp + o + 1];
    f[8] = s[8][rp + o - 1];
    lbm__collide_cell(g, k, x, y, r0 + o, lbm__type(g, r0 + o), f, a);
}

/* all nine cells around x fluid-like (types 0, 3, 4: bits of 0x19) */
LBM_FN int lbm__open3(const unsigned char *tm, const unsigned char *t0, const unsigned char *tp, int x) {
    int m = 1, d;
    for (d = -1; d <= 1; ++d)
        m &= (tm[x + d] < 8 && ((0x19 >> tm[x + d]) & 1)) & (t0[x + d] < 8 && ((0x19 >> t0[x + d]) & 1)) &
             (tp[x + d] < 8 && ((0x19 >> tp[x + d]) & 1));
    return m;
}

/* Any cell: solid cells get zeros; fluid cells gather with bounce-back, edges. */
LBM_FN void lbm__cell(const lbm_grid *g, const lbm__coll *k, int x, int y, lbm__acc *a) {
    size_t c = (size_t)x + (size_t)g->nx * (size_t)y;
    lbm_real f[9];
    int i, side, t = lbm__type(g, c);
    if (!lbm__fluidlike(t)) {
        for (i = 0; i < 9; ++i) g->f_next[i][c] = 0;
        return;
    }
    for (i = 0; i < 9; ++i)
        if (!lbm__pull(g, x, y, i, a, &f[i])) f[i] = 0;
    side = -1;
    if (g->left.kind != LBM_EDGE_PERIODIC) {
        if (x == 0) side = 0;
        else if (x == g->nx - 1) side = 1;
    } else if (!lbm__yperiodic(g)) {
        if (y == 0) side = 2;
        else if (y == g->ny - 1) side = 3;
    }
    if (side >= 0) {
        const lbm_edge *e = side == 0 ? &g->left : side == 1 ? &g->right : side == 2 ? &g->bottom : &g->top;
        int un[3], ou[3], j = 0, m = 0;
        /* unknowns: the three directions pointing into the domain; ou: the three pointing
           out (both in increasing order, the order of the mass ledger's sums) */
        for (i = 1; i < 9; ++i) {
            int cn = side == 0 ? lbm_cx(i) : side == 1 ? -lbm_cx(i) : side == 2 ? lbm_cy(i) : -lbm_cy(i);
            if (cn == 1) un[j++] = i;
            if (cn == -1) ou[m++] = i;
        }
        if (e->kind == LBM_EDGE_OUTFLOW) {
            /* the ghost column (row) outside copies the edge column (row): an unknown whose
               ghost source lies in a solid cell is bounced back here; the others are copied
               from the neighbouring column (row) (zero gradient) */
            int xn = side == 0 ? x + 1 : side == 1 ? x - 1 : x;
            int yn = side == 2 ? y + 1 : side == 3 ? y - 1 : y;
            for (j = 0; j < 3; ++j) {
                int i = un[j], xs = x, ys = y;
                if (side < 2) {
                    ys = y - lbm_cy(i);
                    if (ys < 0) ys += g->ny;
                    if (ys >= g->ny) ys -= g->ny;
                } else {
                    xs = x - lbm_cx(i);
                    if (xs < 0) xs += g->nx;
                    if (xs >= g->nx) xs -= g->nx;
                }
                if (!lbm__fluidlike(lbm__type(g, (size_t)xs + (size_t)g->nx * (size_t)ys)))
                    f[i] = g->f[lbm_opposite(i)][c];
                else if (!lbm__pull(g, xn, yn, i, NULL, &f[i]))
                    f[i] = 0;
            }
        } else {
            lbm__zou_he_side(e, side, side < 2 ? y : x, f);
        }
        for (j = 0; j < 3; ++j) {
            a->out[side] += (double)g->f[ou[j]][c];
            a->in[side] += (double)f[un[j]];
        }
    }
    lbm__collide_cell(g, k, x, y, c, t, f, a);
}

LBM_FN int lbm__fluid3(const unsigned char *tm, const unsigned char *t0, const unsigned char *tp, int x) {
    return !(tm[x - 1] | tm[x] | tm[x + 1] | t0[x - 1] | t0[x] | t0[x + 1] | tp[x - 1] | tp[x] | tp[x + 1]);
}

/* One fused stream-and-collide step (pull), then swaps f and f_next. On failure
   (a status < 0) f, the counters and steps are unchanged. */
LBM_FN int lbm_step(lbm_grid *g) {
    lbm__acc a;
    lbm__coll k;
    int nx, ny, y, i, st = lbm__check_views(g);
    if (st) return st;
    st = lbm__check_params(g);
    if (st) return st;
    k = lbm__coll_make(g);
    nx = g->nx;
    ny = g->ny;
    for (i = 0; i < 4; ++i) a.out[i] = a.in[i] = 0;
    a.wf[0] = a.wf[1] = 0;
    a.neg = a.nonfinite = a.badcell = 0;
    if (g->disks) {
        const lbm_disks *d = g->disks;
        int q;
        if (!g->psm_frac || !g->psm_owner || (d->n > 0 && (!d->fx || !d->fy || !d->torque || !d->x || !d->y)))
            return LBM_ERR_INVALID_ARGUMENT;
        for (q = 0; q < d->n; ++q) d->fx[q] = d->fy[q] = d->torque[q] = 0;
    }
    for (y = 0; y < ny; ++y) {
        size_t rm = (size_t)nx * (size_t)(y == 0 ? ny - 1 : y - 1);
        size_t r0 = (size_t)nx * (size_t)y;
        size_t rp = (size_t)nx * (size_t)(y == ny - 1 ? 0 : y + 1);
        int x;
        if (nx < 3 || (!lbm__yperiodic(g) && (y == 0 || y == ny - 1))) {
            for (x = 0; x < nx; ++x) lbm__cell(g, &k, x, y, &a);
            continue;
        }
        lbm__cell(g, &k, 0, y, &a);
        if (!g->type) {
            lbm__run_fast(g, &k, rm, r0, rp, 1, nx - 1, &a);
        } else {
            const unsigned char *tm = g->type + rm, *t0 = g->type + r0, *tp = g->type + rp;
            x = 1;
            while (x < nx - 1) {
                if (lbm__fluid3(tm, t0, tp, x)) {
                    int xa = x;
                    while (x < nx - 1 && lbm__fluid3(tm, t0, tp, x)) ++x;
                    lbm__run_fast(g, &k, rm, r0, rp, xa, x, &a);
                } else {
                    if (lbm__open3(tm, t0, tp, x)) lbm__cell_open(g, &k, x, y, rm, r0, rp, &a);
                    else lbm__cell(g, &k, x, y, &a);
                    ++x;
                }
            }
        }
        lbm__cell(g, &k, nx - 1, y, &a);
    }
    if ((a.nonfinite || a.neg || a.badcell) && g->disks) {
        int q;
        for (q = 0; q < g->disks->n; ++q) g->disks->fx[q] = g->disks->fy[q] = g->disks->torque[q] = 0;
    }
    if (a.badcell) return LBM_ERR_BAD_CELL_TYPE;
    if (a.nonfinite) return LBM_ERR_NON_FINITE;
    if (a.neg) return LBM_ERR_UNSTABLE;
    for (i = 0; i < 9; ++i) {
        lbm_real *t = g->f[i];
        g->f[i] = g->f_next[i];
        g->f_next[i] = t;
    }
    g->outflow[0] += a.out[0] - a.in[0];
    g->outflow[1] += a.out[1] - a.in[1];
    g->outflow_y[0] += a.out[2] - a.in[2];
    g->outflow_y[1] += a.out[3] - a.in[3];
    g->wall_force[0] = a.wf[0];
    g->wall_force[1] = a.wf[1];
    g->steps += 1;
    return LBM_OK;
}

/* ---- partially saturated method (Noble and Torczynski 1998) ------------------------- */

/* Fraction of cell (cx, cy) (unit square centred there) inside the disk (X, Y, R):
   exact 0 or 1 when the cell is wholly outside or inside, else the fraction of an
   8 x 8 grid of sub-cell centres inside (error <= ~1/64 per cut cell; the total
   solid area is far more accurate, the sub-sampling errors averaging out). The
   sub-centres inside are counted row by row: those of row j with |px| < h_j,
   h_j = sqrt(R^2 - py_j^2), an interval of i (8 square roots per row of cells, shared
   by its cells, not 64 tests per cell). */
/* h[s] = sqrt(R^2 - py_s^2) for the eight sub-rows py_s of cell row cy, or -1 where a
   sub-row misses the disk (shared by all the cells of the row) */
LBM_FN void lbm__disk_rows(double cy, double Y, double R, double *h) {
    int j;
    for (j = 0; j < 8; ++j) {
        double py = cy - 0.5 + (j + 0.5) / 8 - Y, h2 = R * R - py * py;
        h[j] = h2 > 0 ? sqrt(h2) : -1;
    }
}
LBM_FN double lbm__disk_fraction_rows(double cx, double cy, double X, double Y, double R, const double *hr) {
    double dx = fabs(cx - X), dy = fabs(cy - Y), nx_ = dx > 0.5 ? dx - 0.5 : 0, ny_ = dy > 0.5 ? dy - 0.5 : 0;
    double a = cx - 0.5 + 0.5 / 8 - X; /* px of sub-centre i: a + i/8 */
    int j, in = 0;
    if (nx_ * nx_ + ny_ * ny_ >= R * R) return 0;
    if ((dx + 0.5) * (dx + 0.5) + (dy + 0.5) * (dy + 0.5) <= R * R) return 1;
    for (j = 0; j < 8; ++j) {
        double h = hr[j], u, v;
        int lo, hi;
        if (h < 0) continue;
        /* i with -h < a + i/8 < h: the integers strictly inside (u, v) = (8(-h - a), 8(h - a)),
           clipped to 0..7: lo = floor(u) + 1, hi = ceil(v) - 1 (exact, without floor/ceil calls) */
        u = 8 * (-h - a);
        v = 8 * (h - a);
        if (!(v > 0) || !(u < 7)) continue;
        lo = u < 0 ? 0 : (int)u + 1;
        hi = v > 8 ? 7 : ((double)(int)v == v ? (int)v : (int)v + 1) - 1;
        if (hi >= lo) in += hi - lo + 1;
    }
    return in / 64.0;
}
LBM_FN double lbm__disk_fraction(double cx, double cy, double X, double Y, double R) {
    double h[8];
    lbm__disk_rows(cy, Y, R, h);
    return lbm__disk_fraction_rows(cx, cy, X, Y, R, h);
}

/* The index range [lo, hi] of cells a disk of centre x, radius r can touch along an
   axis of n cells: one period at most if periodic, clipped to the grid if not (0: none). */
LBM_FN int lbm__cell_range(double x, double r, int n, int periodic, int *lo, int *hi) {
    double a = floor(x - r) - 1, b = ceil(x + r) + 1;
    if (periodic) {
        if (!(b - a + 1 <= n)) { a = floor(x) - n / 2; b = a + n - 1; }
    } else {
        if (a < 0) a = 0;
        if (b > n - 1) b = n - 1;
        if (a > b) return 0;
    }
    *lo = (int)a; *hi = (int)b;
    return 1;
}

/* Marks the cells the disks cover: for every LBM_FLUID or LBM_PARTIAL cell, frac[c] =
   the covered fraction of the cell (of the disk covering most of it, owner[c]) and
   type[c] = LBM_PARTIAL where frac > 0, LBM_FLUID elsewhere (cells of other types are
   left alone). x (y) wraps when the x (y) edges are periodic. Then point g->disks,
   g->psm_frac = frac, g->psm_owner = owner; call again whenever the disks move. */
LBM_FN int lbm_psm_map(lbm_grid *g, const lbm_disks *d, unsigned char *type, lbm_real *frac, int *owner) {
    size_t n, c;
    int q;
    if (!g || !d || !type || !frac || !owner || lbm_cells(g->nx, g->ny) == 0 || g->type != type)
        return LBM_ERR_INVALID_ARGUMENT;
    if (d->n > 0 && (!d->x || !d->y || !d->r)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < d->n; ++q) {
        if (!lbm__finite(d->x[q]) || !lbm__finite(d->y[q]) || !lbm__finite(d->r[q])) return LBM_ERR_NON_FINITE;
        if (!(d->r[q] >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    }
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        if (type[c] == LBM_PARTIAL) type[c] = LBM_FLUID;
        frac[c] = 0;
        owner[c] = -1;
    }
    for (q = 0; q < d->n; ++q) {
        int xp = g->left.kind == LBM_EDGE_PERIODIC, yp = lbm__yperiodic(g), i0, i1, j0, j1, i, j, xi0, yj;
        double X = d->x[q], Y = d->y[q], R = d->r[q];
        /* the cells to visit: in a periodic direction the centre's image in the box and
           at most one period of cells (the nearest images); on an open one the grid
           only; so the loops stay bounded and every conversion to int in range,
           however large or far away the disk */
        if (xp) X -= g->nx * floor(X / g->nx);
        if (yp) Y -= g->ny * floor(Y / g->ny);
        if (!lbm__cell_range(X, R, g->nx, xp, &i0, &i1) || !lbm__cell_range(Y, R, g->ny, yp, &j0, &j1)) continue;
        xi0 = xp ? ((i0 % g->nx) + g->nx) % g->nx : i0;
        yj = yp ? ((j0 % g->ny) + g->ny) % g->ny : j0;
        /* the wrapped indices advance with i and j (one modulo per disk, not per cell) */
        for (j = j0; j <= j1; ++j, yj = yj + 1 == g->ny && yp ? 0 : yj + 1) {
            int xi = xi0;
            double hr[8];
            if (!yp && (j < 0 || j >= g->ny)) continue;
            lbm__disk_rows(j, Y, R, hr);
            for (i = i0; i <= i1; ++i, xi = xi + 1 == g->nx && xp ? 0 : xi + 1) {
                double e;
                if (!xp && (i < 0 || i >= g->nx)) continue;
                c = (size_t)xi + (size_t)g->nx * (size_t)yj;
                if (type[c] != LBM_FLUID && type[c] != LBM_PARTIAL) continue;
                e = lbm__disk_fraction_rows(i, j, X, Y, R, hr);
                if (e > (double)frac[c]) {
                    frac[c] = (lbm_real)e;
                    owner[c] = q;
                    type[c] = LBM_PARTIAL;
                }
            }
        }
    }
    g->disks = d;
    g->psm_frac = frac;
    g->psm_owner = owner;
    return LBM_OK;
}

/* Noble-Torczynski collision of a cell with solid fraction eps of disk q:
     f_i <- f_i + (1 - B) [collision of f_i with Guo's force] + B Omega_i^s,
     Omega_i^s = f_-i - f_-i^eq(rho, u) + f_i^eq(rho, u_s) - f_i    (the superposition rule),
     B = eps (tau - 1/2) / ((1 - eps) + (tau - 1/2)),
   u_s = v_q + omega_q x (x - X_q) the solid's velocity at the cell centre. The disk
   receives the momentum the solid term takes from the fluid, -B sum_i Omega_i^s c_i,
   and its torque (x - X_q) x that force. */
LBM_FN void lbm__psm(const lbm_grid *g, const lbm__coll *k, int x, int y, size_t c, lbm_real *f,
                     lbm_real *rho_out, lbm_real *usq_out) {
    const lbm_disks *d = g->disks;
    int q = d && g->psm_owner && g->psm_frac ? g->psm_owner[c] : -1, i;
    double eps, tm = (double)g->tau - 0.5, B;
    double rx, ry, usx, usy, Fx = 0, Fy = 0;
    lbm_real fc[9], f0[9], feq[9], feqs[9], rho = 0, jx = 0, jy = 0, ux, uy, usq;
    if (q < 0 || q >= d->n) {
        LBM__COLLIDE(*k, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], *rho_out, *usq_out);
        return;
    }
    eps = (double)g->psm_frac[c];
    B = eps * tm / ((1 - eps) + tm);
    rx = x - d->x[q];
    ry = y - d->y[q];
    if (g->left.kind == LBM_EDGE_PERIODIC) rx -= g->nx * floor(rx / g->nx + 0.5);
    if (lbm__yperiodic(g)) ry -= g->ny * floor(ry / g->ny + 0.5);
    usx = (d->vx ? d->vx[q] : 0) - (d->omega ? d->omega[q] : 0) * ry;
    usy = (d->vy ? d->vy[q] : 0) + (d->omega ? d->omega[q] : 0) * rx;
    for (i = 0; i < 9; ++i) {
        fc[i] = f[i];
        rho += f[i];
    }
    jx = f[1] - f[3] + f[5] - f[6] - f[7] + f[8]; /* sum c_i f_i, in the order of i */
    jy = f[2] - f[4] + f[5] + f[6] - f[7] - f[8];
    ux = (jx + (lbm_real)0.5 * k->fx) / rho;
    uy = (jy + (lbm_real)0.5 * k->fy) / rho;
    lbm_equilibrium(rho, ux, uy, feq);
    lbm_equilibrium(rho, (lbm_real)usx, (lbm_real)usy, feqs);
    LBM__COLLIDE(*k, fc[0], fc[1], fc[2], fc[3], fc[4], fc[5], fc[6], fc[7], fc[8], rho, usq);
    for (i = 0; i < 9; ++i) f0[i] = f[i];
    for (i = 0; i < 9; ++i) {
        int o = lbm_opposite(i);
        double om = (double)f0[o] - (double)feq[o] + (double)feqs[i] - (double)f0[i];
        f[i] = (lbm_real)((double)f0[i] + (1 - B) * ((double)fc[i] - (double)f0[i]) + B * om);
        Fx -= B * om * lbm_cx(i);
        Fy -= B * om * lbm_cy(i);
    }
    d->fx[q] += Fx;
    d->fy[q] += Fy;
    d->torque[q] += rx * Fy - ry * Fx;
    *rho_out = rho;
    *usq_out = usq;
}

/* ---- sources ----------------------------------------------------------------------- */

/* Adds dm[k] at fluid cell cell[k] (k < n) as the rest equilibrium w_i dm (see the
   doc block). All indices are checked first: on failure nothing is changed. */
LBM_FN int lbm_add_mass(lbm_grid *g, int n, const long *cell, const lbm_real *dm) {
    size_t nc;
    int k, i;
    int st = lbm__check_views(g);
    if (st) return st;
    if (n < 0 || (n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    nc = lbm_cells(g->nx, g->ny);
    for (k = 0; k < n; ++k) {
        if (cell[k] < 0 || (size_t)cell[k] >= nc || !lbm__fluidlike(lbm__type(g, (size_t)cell[k])))
            return LBM_ERR_INVALID_ARGUMENT;
        if (!lbm__finite((double)dm[k])) return LBM_ERR_NON_FINITE;
    }
    for (k = 0; k < n; ++k) {
        size_t c = (size_t)cell[k];
        lbm_real m = dm[k], a1 = m * (lbm_real)(1.0 / 9.0), a5 = m * (lbm_real)(1.0 / 36.0);
        lbm_real a0 = m - (4 * a1 + 4 * a5);
        g->f[0][c] += a0;
        for (i = 1; i <= 4; ++i) g->f[i][c] += a1;
        for (i = 5; i <= 8; ++i) g->f[i][c] += a5;
        g->added += (double)a0 + 4.0 * (double)a1 + 4.0 * (double)a5;
    }
    return LBM_OK;
}

/* ---- read-back ------------------------------------------------------------------------ */

/* rho, ux, uy per cell (any may be NULL). Fluid cells: rho = sum f, rho u = sum c f - F/2
   (f post-collision); solid cells: rho = 0 and the wall velocity. */
LBM_FN int lbm_moments(const lbm_grid *g, lbm_real *rho, lbm_real *ux, lbm_real *uy) {
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        int t = lbm__type(g, c);
        lbm_real r = 0, jx = 0, jy = 0;
        if (lbm__fluidlike(t)) {
            int i;
            lbm_real den = t == LBM_POROUS ? 1 - (lbm_real)0.5 * lbm__sigma(g, c) : 1;
            for (i = 0; i < 9; ++i) {
                lbm_real v = g->f[i][c];
                r += v;
                jx += (lbm_real)lbm_cx(i) * v;
                jy += (lbm_real)lbm_cy(i) * v;
            }
            jx = (jx - (lbm_real)0.5 * g->force[0]) / (r * den);
            jy = (jy - (lbm_real)0.5 * g->force[1]) / (r * den);
        } else if (t == LBM_MOVING_WALL) {
            lbm__wall_u(g, c, &jx, &jy);
        }
        if (rho) rho[c] = r;
        if (ux) ux[c] = jx;
        if (uy) uy[c] = jy;
    }
    return LBM_OK;
}

/* Neumaier's compensated sum: s + comp holds the running sum to ~ one rounding */
LBM_FN void lbm__sum_add(double *s, double *comp, double v) {
    double t = *s + v;
    if (fabs(*s) >= fabs(v)) *comp += (*s - t) + v;
    else *comp += (v - t) + *s;
    *s = t;
}

/* Total mass (sum of f over fluid cells), in double, as a compensated (Neumaier) sum:
   correct to about one rounding of the result however many cells are summed (a plain
   sum drifts by ~1e-10 relative over 1e7 populations). */
LBM_FN double lbm_mass(const lbm_grid *g) {
    size_t n, c;
    double m = 0, comp = 0;
    if (lbm__check_views(g)) return 0;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        int i;
        if (!lbm__fluidlike(lbm__type(g, c))) continue;
        for (i = 0; i < 9; ++i) lbm__sum_add(&m, &comp, (double)g->f[i][c]);
    }
    /* on overflow the compensation is inf - inf: report the sum (inf), not NaN */
    return lbm__finite(m) ? m + comp : m;
}

/* Force (and torque) of the fluid on every labelled obstacle, by half-way bounce-back
   momentum exchange (Ladd 1994, Krueger 11.2) on the current state f (post-collision):
   each link from a fluid cell x to a wall cell x + c_i of label k gives obstacle k
       dF = c_i (f_i*(x) + f_-i(x, t+1)) = c_i (2 f_i*(x) - 6 w_i rho_w c_i.u_w),
   u_w the wall cell's velocity (0 for LBM_SOLID), acting at the link's mid-point
   x + c_i/2; torque[k] (may be NULL) is taken about (px[k], py[k]) (NULL: the point
   (0, 0)), with the nearest periodic image of each link. It is the momentum the next
   lbm_step exchanges, so with every wall cell labelled the sum over k is the
   wall_force that step reports (in steady flow: any step's). Labels come from
   g->obstacle (required), k in [0, g->n_obstacles); a wall cell with a label
   outside [-1, n_obstacles) is refused (LBM_ERR_INVALID_ARGUMENT) and fx, fy, torque
   are then left as they were; otherwise they are overwritten. */
LBM_FN int lbm_obstacle_forces(const lbm_grid *g, double *fx, double *fy, double *torque, const double *px,
                               const double *py) {
    size_t n, c;
    int st = lbm__check_views(g), k, x, y, i;
    if (st) return st;
    if (!g->obstacle || g->n_obstacles < 0 || (g->n_obstacles > 0 && (!fx || !fy))) return LBM_ERR_INVALID_ARGUMENT;
    if ((px == NULL) != (py == NULL)) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c)
        if (!lbm__fluidlike(lbm__type(g, c)) && (g->obstacle[c] < -1 || g->obstacle[c] >= g->n_obstacles))
            return LBM_ERR_INVALID_ARGUMENT;
    for (k = 0; k < g->n_obstacles; ++k) {
        fx[k] = fy[k] = 0;
        if (torque) torque[k] = 0;
    }
    for (y = 0; y < g->ny; ++y)
        for (x = 0; x < g->nx; ++x) {
            c = (size_t)x + (size_t)g->nx * (size_t)y;
            if (!lbm__fluidlike(lbm__type(g, c))) continue;
            for (i = 1; i < 9; ++i) {
                int cx = lbm_cx(i), cy = lbm_cy(i), xs = x + cx, ys = y + cy, t;
                size_t s;
                double dfx, dfy, v;
                if (xs < 0 || xs >= g->nx) {
                    if (g->left.kind != LBM_EDGE_PERIODIC) continue;
                    xs = xs < 0 ? xs + g->nx : xs - g->nx;
                }
                if (ys < 0 || ys >= g->ny) {
                    if (!lbm__yperiodic(g)) continue;
                    ys = ys < 0 ? ys + g->ny : ys - g->ny;
                }
                s = (size_t)xs + (size_t)g->nx * (size_t)ys;
                t = lbm__type(g, s);
                if (lbm__fluidlike(t) || (k = g->obstacle[s]) < 0) continue;
                v = 2 * (double)g->f[i][c];
                if (t == LBM_MOVING_WALL) {
                    lbm_real wx, wy;
                    lbm__wall_u(g, s, &wx, &wy);
                    v -= 6 * (double)lbm_weight(i) * (double)g->rho_wall * (cx * (double)wx + cy * (double)wy);
                }
                dfx = cx * v;
                dfy = cy * v;
                fx[k] += dfx;
                fy[k] += dfy;
                if (torque) {
                    double rx = x + 0.5 * cx - (px ? px[k] : 0), ry = y + 0.5 * cy - (py ? py[k] : 0);
                    if (g->left.kind == LBM_EDGE_PERIODIC) rx -= g->nx * floor(rx / g->nx + 0.5);
                    if (lbm__yperiodic(g)) ry -= g->ny * floor(ry / g->ny + 0.5);
                    torque[k] += rx * dfy - ry * dfx;
                }
            }
        }
    return LBM_OK;
}

LBM_FN int lbm_get_stats(const lbm_grid *g, lbm_stats *s) {
    size_t n, c;
    int st = lbm__check_views(g);
    double u2max = 0, comp = 0;
    if (!s) return LBM_ERR_INVALID_ARGUMENT;
    s->mass = s->rho_min = s->rho_max = s->u_max = s->mach = s->tau = s->nu = 0;
    if (st) return st;
    s->rho_min = HUGE_VAL;
    s->rho_max = -HUGE_VAL;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        double r = 0, jx = 0, jy = 0, u2, den;
        int i, t = lbm__type(g, c);
        if (!lbm__fluidlike(t)) continue;
        den = t == LBM_POROUS ? 1 - 0.5 * (double)lbm__sigma(g, c) : 1;
        for (i = 0; i < 9; ++i) {
            double v = (double)g->f[i][c];
            r += v;
            jx += lbm_cx(i) * v;
            jy += lbm_cy(i) * v;
        }
        lbm__sum_add(&s->mass, &comp, r);
        if (r < s->rho_min) s->rho_min = r;
        if (r > s->rho_max) s->rho_max = r;
        jx = (jx - 0.5 * (double)g->force[0]) / (r * den);
        jy = (jy - 0.5 * (double)g->force[1]) / (r * den);
        u2 = jx * jx + jy * jy;
        if (!(u2 <= u2max)) u2max = u2; /* NaN propagates */
    }
    if (lbm__finite(s->mass)) s->mass += comp;
    s->u_max = sqrt(u2max);
    s->mach = s->u_max / sqrt(LBM_CS2);
    s->tau = (double)g->tau;
    s->nu = LBM_CS2 * ((double)g->tau - 0.5);
    return LBM_OK;
}

/* ---- unit conversion (physical SI <-> lattice) --------------------------------------- */

LBM_FN double lbm_tau_from_nu(double nu, double dx, double dt) { return 0.5 + 3.0 * nu * dt / (dx * dx); }
LBM_FN double lbm_nu_from_tau(double tau, double dx, double dt) { return (tau - 0.5) * dx * dx / (3.0 * dt); }
LBM_FN double lbm_dt_from_tau(double nu, double dx, double tau) { return (tau - 0.5) * dx * dx / (3.0 * nu); }
LBM_FN double lbm_to_lattice_velocity(double u, double dx, double dt) { return u * dt / dx; }
LBM_FN double lbm_to_lattice_accel(double a, double dx, double dt) { return a * dt * dt / dx; }

/* What decides a scene's stability and accuracy, from its physical numbers. */
typedef struct lbm_units {
    double tau;        /* 1/2 + 3 nu dt / dx^2 */
    double u_lattice;  /* u_max dt / dx */
    double mach;       /* u_lattice / c_s */
} lbm_units;

/* Fills *out (when the arguments are valid) and checks it: LBM_ERR_BAD_TAU for
   tau <= 1/2, LBM_ERR_MACH for a Mach number above mach_max, LBM_OK else;
   LBM_ERR_INVALID_ARGUMENT (out untouched) for a non-positive or non-finite
   nu, dx, dt or mach_max, a negative or non-finite u_max, or a NULL out. */
LBM_FN int lbm_units_check(double nu, double dx, double dt, double u_max, double mach_max, lbm_units *out) {
    lbm_units u;
    if (!out || !(nu > 0) || !(dx > 0) || !(dt > 0) || !(mach_max > 0) || !(u_max >= 0) || !lbm__finite(nu) ||
        !lbm__finite(dx) || !lbm__finite(dt) || !lbm__finite(u_max) || !lbm__finite(mach_max))
        return LBM_ERR_INVALID_ARGUMENT;
    u.tau = lbm_tau_from_nu(nu, dx, dt);
    u.u_lattice = lbm_to_lattice_velocity(u_max, dx, dt);
    u.mach = u.u_lattice / sqrt(LBM_CS2);
    *out = u;
    if (!(u.tau > 0.5) || !lbm__finite(u.tau)) return LBM_ERR_BAD_TAU;
    if (!(u.mach <= mach_max)) return LBM_ERR_MACH;
    return LBM_OK;
}

#endif /* LBM_H */
