/* coaldiff.h - gas diffusion and desorption between the particles of a
   packing; header-only C99, and C++11.

   For hosts that model gas leaving a granular or breaking solid (coal, after
   the paper this library follows): every particle carries a concentration,
   touching particles exchange along links, particles at the outside exchange
   with an environment, and the amount that leaves is booked exactly. Four
   integrators (explicit Euler, RKL2 super-time-stepping, backward Euler,
   Crank-Nicolson), the exposure of a sample whose bonds break, and Crank's
   analytic solutions for the plane sheet and the cylinder (with the Bessel
   functions they need) to validate against. The caller owns every array,
   including one scratch block; the header allocates nothing and keeps no
   global state.

   CONFIGURATION (define before including)
     CD_REAL      floating type of concentrations, measures and conductances:
                  double (default) or float (halves the memory traffic). Time
                  steps, stability limits and budgets are double in both.
     CD_FN        function attributes (default static inline); a CUDA or
                  OpenMP host may redefine it.
     CD_RESTRICT  the restrict qualifier (default: restrict in C, __restrict in
                  C++); a host may use it too.
     CD_EULER_DEPTH  most Euler sub-steps of cd_advance taken in one pass over
                  memory (default 4; 1: one pass per sub-step). Any value gives
                  the same bits (THE LINK KERNEL AND THREADS).

   API, IN THE ORDER A USER CALLS IT
     cd_system s = cd_default_system();    then point s.p and s.l at your arrays
     cd_work_bytes(&s, method)             bytes of scratch that cd_check,
                                           cd_prepare and the steps of that
                                           method need (0: invalid counts, or
                                           none needed)
     s.work = block; s.work_bytes = size;  one block, the caller's, aligned to a
                                           double; a short one is refused
                                           (CD_ERR_WORK_SIZE) before anything
                                           is written
     cd_check(&s, &where)                  full validation; where = the particle
                                           or link index at fault (-1: none)
     cd_prepare(&s)                        the stability limit into s.dt_max;
                                           again after changing links, g,
                                           measures, roles or k_env
     cd_stable_dt(&s, &dt)                 the limit, without storing it
     cd_step(&s, method, dt)               one step (also cd_step_euler,
                                           cd_step_rkl2, cd_step_backward_euler,
                                           cd_step_crank_nicolson)
     cd_advance(&s, method, dt)            covers dt: Euler sub-cycles, RKL2
                                           picks its stages (cd_rkl2_stages),
                                           the implicit methods take one step
     cd_get_stats(&s, &stats)              held, released, rounding, their
                                           total, dt_max, last iterations
     cd_status_message(status)             the text of any status
   A distributed host (DISTRIBUTED RUNS below) also sets, before cd_prepare:
     s.p.n_ghost = ghosts;                 the last particles are copies of
                                           other ranks' (owned first, ghosts after)
     s.comm.reduce, s.comm.halo, s.comm.ctx  its sum/max over the ranks and its
                                           ghost exchange of an array (NULL: serial)
   The exposure of a sample whose bonds break (any packing; the views s.p and
   s.l stay const, the exposure holds the same arrays writable):
     cd_exposure e = cd_default_exposure();  e.k_env, e.role, e.g: the arrays
                                           s.p.k_env, s.p.role, s.l.g point at;
                                           e.k_surface; e.open_i, e.open_j or
                                           e.open_all
     cd_surface_from_coordination(&s, z, g, k_surface)  k_surface[i] =
                                           (z - links of i) g, e.g. z = 6 for
                                           the hexagonal packing, 12 for FCC
     cd_expose_surface(&s, &e)             k_env = k_surface, exposed where > 0;
                                           then cd_prepare
     cd_open_links(&s, &e, links, count, &opened)  opens broken bonds: g = 0,
                                           k_env += open_i / open_j, both ends
                                           exposed, s.dt_max recomputed
   Crank's solutions (plain double, independent of CD_REAL; formulas,
   truncation and accuracy below):
     cd_sheet_loss(tau, tol), cd_sheet_loss_terms(tau, n), cd_sheet_loss_tail(tau, n),
     cd_sheet_loss_short(tau, n), cd_ierfc(x), cd_sheet_profile(xi, tau, C0, C1, C2, n),
     cd_sheet_half_tau(), cd_sheet_half_tau_closed(),
     cd_cylinder_loss(tau, tol), cd_cylinder_loss_terms(tau, n), cd_cylinder_loss_tail(tau, n),
     cd_cylinder_loss_short(tau, n), cd_cylinder_profile(rho, tau, C0, C1, n),
     cd_cylinder_half_tau(), cd_bessel_j0(x), cd_bessel_j1(x), cd_bessel_j0_zero(n),
     cd_bessel_j0_zeros(n, alpha), and Crank's sphere: cd_sphere_loss(tau, tol)
     and its companions (the sphere section near the end)
   Laguerre cells of any packing of disks or spheres, and the conductances
   from them (their own section, with its API list, near the end):
     cd_cells_pairs, cd_cells_compute, cd_cells_cell, cd_cells_links,
     cd_cells_boundary, cd_cells_opening

   EXAMPLE (two cells of measure 1 joined by one link; the second is a
   reservoir held at 0, so the first one's gas leaves through it, halving at
   every step of dt_max / 2: held 0.000977, released 0.999 after ten)
     #include <stdio.h>
     #include <stdlib.h>
     #include "coaldiff.h"
     int main(void) {
         cd_real c[2] = {1, 0};
         unsigned char role[2] = {CD_FREE, CD_FIXED};
         int li[1] = {0}, lj[1] = {1}, k, st;
         cd_system s = cd_default_system();
         cd_stats stats;
         s.p.n = 2; s.p.c = c; s.p.role = role;
         s.l.n = 1; s.l.i = li; s.l.j = lj; s.l.g_all = 0.5;
         s.work_bytes = cd_work_bytes(&s, CD_EULER);
         s.work = malloc(s.work_bytes);
         st = cd_check(&s, NULL);
         if (st == CD_OK) st = cd_prepare(&s);
         for (k = 0; st == CD_OK && k < 10; ++k) st = cd_step(&s, CD_EULER, 0.5 * s.dt_max);
         if (st == CD_OK) st = cd_get_stats(&s, &stats);
         if (st == CD_OK) printf("held %g, released %g\n", stats.held, stats.released);
         else fprintf(stderr, "%s\n", cd_status_message(st));
         free(s.work);
         return st == CD_OK ? 0 : 1;
     }

   THE MODEL
   Every particle i carries a gas concentration c[i] (an amount per unit cell
   measure: per unit area in 2D, per unit volume in 3D) and a cell measure
   m[i]. Touching particles i, j are joined by a link of conductance g_ij (the
   paper's particle-scale diffusion coefficient D_p). In one time step dt a
   link moves the amount

       q_ij = g_ij (c_i - c_j) dt                                  (paper eq. 1)

   from i to j, and each particle's concentration changes by its net amount
   divided by its cell measure. This is explicit Euler for

       m_i dc_i/dt = sum_j g_ij (c_j - c_i) + k_i (c_env,i - c_i)   (exposed)

   A particle has one of three roles:
     CD_FREE     exchanges along its links only;
     CD_FIXED    held at its concentration (a reservoir, e.g. a boundary row);
                 what flows into it has left the sample ("released");
     CD_EXPOSED  free, and also exchanges with an outside environment of
                 concentration c_env[i] through the conductance k_env[i];
                 what flows out to the environment is released.

   On the regular hexagonal packing of radius-r disks with cell area
   A = (sqrt(3)/2)(2r)^2 = 2 sqrt(3) r^2, the scheme is a consistent
   discretisation of dc/dt = D_m lap(c) with D_m = sqrt(3) D_p (paper eq. 2):
   for a smooth field, sum_j (c_j - c_i) over the six neighbours at distance
   d = 2r is (1/2) sum_j (e_j . grad)^2 c = (1/2)(6 d^2 / 2) lap c
   = 6 r^2 lap c, so dc/dt = (D_p / A) 6 r^2 lap c = sqrt(3) D_p lap c.

   BUDGETS
   held = sum of m_i c_i over the non-fixed particles (cd_get_stats), and
   s.released the amount that left; held + released = initial to round-off
   for every method and any dt (~1e-14 relative over 1e5 steps in double).
   Explicit Euler books what its update moves across the sample's boundary.
   RKL2 and the implicit steps book the fall of the amount held,
   sum m_i (c_old,i - c_new,i): their equations make it the amount that
   crossed (to the CG residual), and it does not cancel the way the fluxes
   do (dt (flux in - flux out) near a steady state grows with dt, the
   recurrence of RKL2's total with its stages). Where it left is kept too
   if p.released_each is set: every method adds each particle's part
   (fixed: what flowed in; exposed: what left to the environment), the
   amount a host hands to a fluid next to the particle. Its sum is
   s.released to round-off for Euler, to the rounding of the stages for
   RKL2 (~1e-13 at a few stages) and to the CG tolerance for the implicit
   steps, relative to the largest part.
   With CD_REAL float a concentration cannot take up a change below its
   resolution: the amount so created or lost is counted in s.rounding
   (held + released - rounding = initial to float round-off, ~1e-9 relative
   after 1e4 steps, while rounding itself reaches ~1e-5). The Euler step
   counts it particle by particle, the implicit steps the rounding of their
   solution to CD_REAL (one extra pass in float builds); RKL2 keeps its
   stages in CD_REAL, so released takes up their rounding. In double builds
   it is not tracked (it stays 0).

   STABILITY
   The explicit step is a convex combination of old values (hence positive,
   bounded by the old extremes, and stable) when, for every non-fixed i,
       dt <= m_i / (sum_j g_ij + k_i)                  (cd_stable_dt)
   (Gershgorin's bound on the step's matrix). The L2 stability limit
   2/lambda_max is larger (by 4/3 on the interior of the hexagonal lattice),
   but between the two the step is no longer monotone and can create negative
   concentrations, so steps above it are refused with CD_ERR_UNSTABLE and
   change nothing. cd_prepare stores the limit in s.dt_max rounded down to a
   value of CD_REAL, so that a dt <= s.dt_max cast to CD_REAL never lands
   above it (CD_ERR_NO_STABLE_STEP when that value is 0; the largest finite
   CD_REAL when the limit is larger; HUGE_VAL when nothing exchanges).

   INTEGRATORS (cd_step with a cd_method; cd_advance to cover any dt)
     CD_EULER           explicit, dt <= dt_max; positive; first order. cd_advance
                        sub-cycles: the fewest equal steps <= dt_max.
     CD_RKL2            Runge-Kutta-Legendre super-time-stepping (Meyer, Balsara,
                        Aslam 2014): s stages cover dt <= dt_max (s^2+s-2)/4, so
                        a step of 100 dt_max costs 19 rate evaluations; second
                        order for a fixed s; not positivity-preserving.
     CD_BACKWARD_EULER  implicit, any dt; positive (an M-matrix); first order.
     CD_CRANK_NICOLSON  implicit, any dt; second order; positive for dt <= 2 dt_max.
   The implicit steps solve (M + theta dt L) x = rhs by conjugate gradients
   (Jacobi preconditioner, matrix-free on the links) to s.cg_tol relative
   residual, within s.cg_max_iter iterations or CD_ERR_NO_CONVERGENCE.
   One call starts at most s.max_substeps Euler sub-steps (cd_advance) or RKL2
   stages (default 1e6, about a second per 1e4 particles); above it
   CD_ERR_TOO_MUCH_WORK. Orders and budgets are checked against the exact
   semi-discrete solution in tests/test_integrators.c.

   DISTRIBUTED RUNS (domain decomposition; the header includes no MPI)
   A rank holds a cd_system of its owned particles 0 .. n - n_ghost - 1, then
   its ghosts n - n_ghost .. n - 1: copies of particles other ranks own,
   with the owners' roles, measures and environment. A ghost's concentration
   is read by the links to it and never updated; it books no release and is
   not counted in held; the stability limit is the owned particles'. The
   links are those of the serial list with at least one owned end (a link
   between two ghosts is refused, CD_ERR_GHOST), in the serial order, each
   end kept on its side; the local numbering may be any. Each owned particle
   then sums its links in the serial order and grouping (the serial list
   with each particle's links as the first end kept together, as the packing
   builders list them, guarantees that the filtering joins no groups), so
   that, with every ghost holding its owner's value at the start of a step,
   the owned concentrations and released_each after the step have the
   serial step's bits for Euler and RKL2 (tests/test_coaldiff_ghosts.c).
   The host's part:
     - after each step (each cd_advance), the exchange: every ghost's c
       from its owner;
     - s.comm.reduce(ctx, v, n, op): v[0 .. n) summed (CD_REDUCE_SUM) or
       maximised (CD_REDUCE_MAX) over the ranks in place, the same result on
       every rank (MPI_Allreduce); cd_prepare and cd_stable_dt take the
       least limit over the ranks through it, the implicit steps their scales,
       the CG dot products and its convergence test, RKL2 and the implicit
       steps their verdict (every rank commits or none). The sums' order
       over the ranks is the host's: the implicit steps match the serial ones
       to round-off (~1e-15 relative), not to the bit;
     - s.comm.halo(ctx, v): the ghost entries of v (n reals indexed as c)
       from the owners' entries of the same array (each rank passes its
       own): RKL2 calls it before each stage after the first, the implicit
       steps before each product with the matrix, cd_advance (Euler) on c
       after each sub-step but the last (with ghosts, an advance of more
       than one sub-step and no halo hook is refused, CD_ERR_GHOST, with
       nothing written);
     - the budgets: each rank's held and released are its own particles';
       summed over the ranks they are the serial budget to round-off (the
       implicit and RKL2 steps' released is the fall of each rank's amount
       held, so it includes what crossed to other ranks; the sum cancels
       it). cd_get_stats calls no hook. Euler books, per step, each fixed
       and exposed particle's amount in index order: a host that keeps
       released_each (cleared before each step) and sums those amounts in
       the serial order gets the serial released total bit for bit
       (examples/mpi_sheet.c).
   Every rank calls cd_prepare, cd_stable_dt, each non-Euler step and,
   with ghosts, each cd_advance the same number of times, with the same dt
   (the hooks are collective); cd_open_links and cd_step_euler call no hook
   and may be called on one rank alone (then cd_prepare on all). With a
   reduce hook, each collective call first checks what it reads on its own
   rank (views, settings, work block, roles; cd_prepare and cd_stable_dt
   also the measures and conductances) and reduces that status before any
   other hook: a fault found on one rank returns the same status on every
   rank (the most negative code when several differ), nothing written. In
   that reduce RKL2 also agrees its stage count and cd_advance its sub-step
   count: the largest any rank needs (stable on every rank, as a rank's
   dt_max left by cd_open_links may differ), refused (CD_ERR_TOO_MUCH_WORK)
   above the least s.max_substeps. A fault found later (a non-finite
   result in an Euler sub-step of cd_advance, a link index found out of
   range inside a step) may still return on one rank only: a host treats
   a status other than CD_OK on any rank as fatal to the run. A hook
   returning non-zero gives CD_ERR_HOOK.

   THE LINK KERNEL AND THREADS
   cd_prepare lays the links out at the start of the work block as rows:
   every particle's links in link order, as runs of consecutive particles
   whose links have the same offsets j - i (a few runs per row of a regular
   packing, summed in vectors), each link's conductance stored once where
   the links' offsets allow it. Each particle sums its own row in the order
   and grouping of the link list, so the rows give the link list's bits;
   a step whose views no longer match the rows (other arrays or counts)
   reads the link list. Where the runs are short (fewer than half of the
   links' entries in runs that the vector loops take: a random packing,
   whose runs are one particle long) the steps on one thread read the link
   list instead, with the same bits and about a third of the rows'
   instructions per link; cd_prepare decides it from the links, and several
   threads still share the rows. The rows also hold each particle's
   1 / measure (either way): new values in the same measure array take
   effect at the next cd_prepare, as the stability limit does. cd_advance
   takes its Euler sub-steps (on rows that are not short) up to
   CD_EULER_DEPTH at a time in one pass (a wavefront over the particle order:
   while sub-step 1 updates a chunk of particles, sub-step s updates the
   chunk (s - 1) band particles behind it, reading sub-step s - 1's values
   from a ring in the work block), so that the rows, roles, conductances and
   measures are read from memory once for those sub-steps; each particle
   sums and each sub-step books exactly as a pass of one step does, so the
   bits are those of the sub-steps taken one at a time. It runs on one
   thread, without ghosts and without released_each, when its rings (a few
   times the band, each) fit the Euler scratch; else, and after any fault
   (which the sub-steps then report one at a time), one pass per sub-step
   (tests/test_coaldiff_deep.c).
   Built with OpenMP (-fopenmp; without it nothing
   changes and nothing is required), the steps split the particles into
   blocks of 4096 among the threads and form every sum per block in index
   order, then over the blocks in order: the same bits for any number of
   threads (tests/test_coaldiff_threads.c).

   FAILURES
   A call that returns a status other than CD_OK has changed none of the
   caller's arrays, none of the budgets and not s.dt_max. A step whose result
   would not be finite (in the state, in released_each or in the budgets)
   returns CD_ERR_NON_FINITE: explicit Euler writes in place while it keeps
   the old concentrations in its work block and puts them back on that path
   only; the other methods work in the block and copy at the end. cd_advance
   with Euler is a sequence of such steps: when a sub-step other than the
   first fails, the state is that after the sub-steps before it
   (s.last_iterations says how many). The steps do not repeat cd_check; they
   validate cheaply what they index (link ranges, roles, environment arrays),
   so that skipping cd_check or cd_prepare after a change can give a status
   but never an access out of bounds.

   EXPOSURE (the paper's rule, and any packing)
   A particle of the intact sample has a surface conductance k_surface[i] to
   the outside (k_env = k_surface, exposed where it is > 0). When the bond
   of link k breaks, the link is opened: its conductance becomes 0 and each
   end gains the conductance of the new face on its side, open_i[k] and
   open_j[k] (or open_all), and is exposed. The paper's hexagonal rule is
   k_surface[i] = (6 - links_i) D_p and open = D_p (a particle short of bonds
   is exposed through each missing one); cd_surface_from_coordination gives
   (z - links_i) g for any coordination z. A cell-based version uses the same
   calls with other numbers: open_i = D_m A_ij / h_i on each side of the face
   A_ij, and k_surface from the cells' boundary faces. A fixed particle stays
   fixed (its k_env and role are left as they are).

   CRANK'S ANALYTIC SOLUTIONS (plain double, independent of CD_REAL)
   Cylinder of radius a (paper eqs. 11-12, Crank 5.22 and 5.52), tau = D t / a^2:
     M_t/M_inf = 1 - sum_n (4/alpha_n^2) e^{-alpha_n^2 tau}, alpha_n the roots of J0;
     the short-time series below tau = 0.01; tau_1/2 = 0.0630581942. J0, J1 and
     their roots are computed here (accurate to ~3e-16 absolute; no GSL).
   Plane sheet 0 < x < l, c = C1 at x = 0, C2 at x = l, C0 inside at t = 0,
   tau = D t / l^2 (Crank, The Mathematics of Diffusion, 2nd ed., 4.3):
     profile   c(x,t) = C1 + (C2-C1) x/l
                 + (2/pi) sum_n (C2 cos(n pi) - C1)/n sin(n pi x/l) e^{-n^2 pi^2 tau}
                 + (4 C0/pi) sum_m 1/(2m+1) sin((2m+1) pi x/l) e^{-(2m+1)^2 pi^2 tau}
                                          (paper eq. 5, with its '+ exp' read as '* exp')
     loss      M_t/M_inf = 1 - (8/pi^2) sum_m e^{-(2m+1)^2 pi^2 tau}/(2m+1)^2   (eq. 6)
               (the same curve for C1 != C2: the even modes carry no net amount)
     short t   M_t/M_inf = 4 sqrt(tau) [1/sqrt(pi) + 2 sum_n (-1)^n ierfc(n/(2 sqrt(tau)))]
               (Crank 4.20 with the half thickness l/2)
     half time tau_1/2 = 0.04918268488... (root of eq. 6 = 1/2, cd_sheet_half_tau)
               eq. 7 (power 9): -ln(pi^2/16 - (pi^2/16)^9/9)/pi^2 = 0.04918746...,
               9.7e-5 relative above the root (cd_sheet_half_tau_closed).
   Truncation: after N terms of eq. 6 the omitted tail is at most
       (8/pi^2) e^{-(2N+1)^2 pi^2 tau} / ((2N+1)^2 (1 - e^{-4(2N+1) pi^2 tau}))
   (cd_sheet_loss_tail); the short-time series alternates with decreasing terms,
   so its error is below the first omitted term. cd_sheet_loss(tau, tol) picks
   the series and the number of terms that meet tol.
   Arguments: every function of these returns NaN for a NaN argument and
   only then. tau < 0 (before the start) gives the loss 0 and the initial
   profile; tau = inf the loss 1 and the final profile; a position outside
   the body (xi outside [0, 1], rho > 1) the boundary value there (rho < 0 as
   |rho|); the series functions sum the n terms asked for (n <= 0: none),
   skipping those that underflow to 0. The profiles of non-finite
   concentrations are not defined (inf - inf).

   LICENCE: MIT, full text at the end of this file.
*/
#ifndef COALDIFF_H
#define COALDIFF_H

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define CD_VERSION_MAJOR 0
#define CD_VERSION_MINOR 2

#ifndef CD_REAL
#define CD_REAL double
#endif
#ifndef CD_FN
#define CD_FN static inline
#define CD__FN_DEFAULT
#endif
#ifndef CD_RESTRICT
#if defined(__cplusplus)
#define CD_RESTRICT __restrict
#else
#define CD_RESTRICT restrict
#endif
#endif
#ifndef CD_SIMD_BYTES
#if defined(__GNUC__) && defined(__AVX__)
#define CD_SIMD_BYTES 32
#elif defined(__GNUC__)
#define CD_SIMD_BYTES 16
#else
#define CD_SIMD_BYTES 0
#endif
#endif
#if CD_SIMD_BYTES != 0 && CD_SIMD_BYTES != 16 && CD_SIMD_BYTES != 32 && CD_SIMD_BYTES != 64
#error "CD_SIMD_BYTES must be 0, 16, 32 or 64"
#endif

/* The rare paths of the link kernel, kept out of its loops (GCC and clang,
   with the default CD_FN). */
#if defined(__GNUC__) && defined(CD__FN_DEFAULT)
#define CD__FN_COLD static __attribute__((noinline, cold, unused))
#else
#define CD__FN_COLD CD_FN
#endif

#if defined(_OPENMP)
#include <omp.h>
#define CD__OMP(...) _Pragma(#__VA_ARGS__)
#else
#define CD__OMP(...)
#endif

typedef CD_REAL cd_real;

/* ---- statuses: one list, so every code has a stable name, number and text */
#define CD__STATUS_LIST(X)                                                              \
    X(CD_OK, 0, "ok")                                                                    \
    X(CD_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, negative count, a misaligned work block, or a time step that is negative, not finite or beyond the real type's range)") \
    X(CD_ERR_UNSTABLE, -2, "time step above the explicit stability limit s.dt_max; nothing was changed") \
    X(CD_ERR_NOT_PREPARED, -3, "the system has no stability limit yet: call cd_prepare() after setting its arrays") \
    X(CD_ERR_INDEX_RANGE, -4, "a link names a particle index outside [0, n)")            \
    X(CD_ERR_SELF_LINK, -5, "a link joins a particle to itself")                         \
    X(CD_ERR_DUPLICATE_LINK, -6, "two links join the same pair of particles")            \
    X(CD_ERR_NEGATIVE_CONDUCTANCE, -7, "a link conductance or exposure coefficient is negative") \
    X(CD_ERR_BAD_MEASURE, -8, "a cell measure (area or volume) is zero or negative")     \
    X(CD_ERR_NON_FINITE, -9, "a concentration, measure, conductance or coefficient is NaN or infinite, or a result would be; nothing was changed") \
    X(CD_ERR_BAD_ROLE, -10, "a role is not CD_FREE, CD_FIXED or CD_EXPOSED")             \
    X(CD_ERR_NO_ENVIRONMENT, -11, "a particle is CD_EXPOSED but k_env or c_env is NULL")  \
    X(CD_ERR_BAD_METHOD, -12, "unknown integration method")                            \
    X(CD_ERR_NO_CONVERGENCE, -13, "the implicit step's conjugate gradients did not reach cg_tol in cg_max_iter iterations; nothing was changed") \
    X(CD_ERR_WORK_SIZE, -14, "work block missing or shorter than cd_work_bytes() says") \
    X(CD_ERR_TOO_MUCH_WORK, -15, "one call would start more Euler sub-steps or RKL2 stages than s.max_substeps; nothing was changed") \
    X(CD_ERR_TINY_MEASURE, -16, "a cell measure is below the smallest normal value of the real type (its reciprocal overflows)") \
    X(CD_ERR_NO_STABLE_STEP, -17, "the stability limit underflows to 0 in the real type: the conductances are too large for the measures") \
    X(CD_ERR_BAD_SETTING, -18, "a setting is out of range: cg_tol must be finite and > 0, cg_max_iter >= 0, max_substeps >= 1") \
    X(CD_ERR_COORDINATION, -19, "a particle has more links than the coordination z given to cd_surface_from_coordination()") \
    X(CD_ERR_GHOST, -20, "p.n_ghost is outside [0, p.n], or a link joins two ghosts (links join owned particles, or an owned particle and a ghost)") \
    X(CD_ERR_HOOK, -21, "the host's reduce or halo hook (s.comm) returned non-zero") \
    X(CD_ERR_CELL_INCOMPLETE, -30, "a Laguerre cell could not be proven complete from the candidate pairs (rc too small or pairs missing); where = the particle") \
    X(CD_ERR_CELL_CAPACITY, -31, "a Laguerre cell needs more vertices or faces than cd_cells_spec.max_vertices allows; where = the particle") \
    X(CD_ERR_OUTPUT_CAPACITY, -32, "an output list (pairs, boundary faces or a cell's faces) is shorter than what was found; the count needed was written, nothing else") \
    X(CD_ERR_COINCIDENT, -33, "two particles of equal radius share a centre: their power cells are not defined; where = the pair") \
    X(CD_ERR_CELL_DEGENERATE, -34, "a Laguerre cell met planes it cannot order within cd_cells_spec.tol (nearly coincident cuts); where = the particle") \
    X(CD_ERR_NEGATIVE_RADIUS, -35, "a radius is negative; where = the particle") \
    X(CD_ERR_BAD_BOUNDARY, -36, "the cells' boundary is invalid (lo >= hi, or a half-space with a zero or non-finite normal or offset); where = the plane") \
    X(CD_ERR_FACE_BEHIND, -37, "a face to be opened or held lies at or behind its particle's centre (h <= 0): D_m A / h is not a positive conductance; where = the face")

enum {
#define CD__ENUM(name, value, text) name = value,
    CD__STATUS_LIST(CD__ENUM)
#undef CD__ENUM
};

/* particle roles */
enum { CD_FREE = 0, CD_FIXED = 1, CD_EXPOSED = 2 };

/* integration methods (cd_step, cd_advance) */
typedef enum cd_method {
    CD_EULER = 0,          /* explicit Euler, dt <= dt_max: positive, first order */
    CD_RKL2 = 1,           /* Runge-Kutta-Legendre super-time-stepping: s stages, stable for
                              dt <= dt_max (s^2 + s - 2)/4, second order, not positivity-proof */
    CD_BACKWARD_EULER = 2, /* implicit, any dt: positive, first order */
    CD_CRANK_NICOLSON = 3  /* implicit, any dt: second order, positive for dt <= 2 dt_max */
} cd_method;

/* ---- views on the caller's arrays ------------------------------------------ */

typedef struct cd_particles {
    int n;                       /* number of particles */
    cd_real *c;                  /* concentration, amount per unit measure; updated in place */
    const cd_real *measure;      /* cell measure (area in 2D), > 0; NULL: all measure_all */
    cd_real measure_all;
    const unsigned char *role;   /* CD_FREE / CD_FIXED / CD_EXPOSED; NULL: all CD_FREE */
    const cd_real *k_env;        /* exposed only: conductance to the environment (as g) */
    const cd_real *c_env;        /* exposed only: environment concentration */
    double *released_each;       /* optional: amount each particle released, added to by every
                                    step (fixed: what flowed in; exposed: what left to the
                                    environment; free: 0); NULL: not kept (no cost) */
    int n_ghost;                 /* the last n_ghost of the n particles are ghosts: copies of
                                    particles another rank owns (DISTRIBUTED RUNS); 0: none */
} cd_particles;

typedef struct cd_links {
    int n;                       /* number of links */
    const int *i, *j;            /* the two particles of each link */
    const cd_real *g;            /* conductance per link (D_p); NULL: all g_all */
    cd_real g_all;
} cd_links;

/* A distributed host's hooks (DISTRIBUTED RUNS); all NULL: one rank. Each
   returns 0 on success (else the call returns CD_ERR_HOOK). */
enum { CD_REDUCE_SUM = 0, CD_REDUCE_MAX = 1 };
typedef struct cd_comm {
    int (*reduce)(void *ctx, double *v, int n, int op); /* v[0 .. n) combined over the ranks in
                                    place, elementwise: CD_REDUCE_SUM or CD_REDUCE_MAX */
    int (*halo)(void *ctx, cd_real *v); /* the ghost entries of v (p.n reals indexed as p.c)
                                    from their owners' entries of the same array */
    void *ctx;                   /* passed to both */
} cd_comm;

typedef struct cd_system {
    cd_particles p;
    cd_links l;
    cd_comm comm;                /* distributed runs: the host's reduce and halo hooks */
    void *work;                  /* scratch, the caller's: >= cd_work_bytes(s, method) bytes,
                                    aligned to a double; its contents between calls are
                                    undefined */
    size_t work_bytes;           /* its length in bytes */
    double dt_max;               /* stability limit set by cd_prepare() (a cd_real value);
                                    0: not prepared */
    double released;             /* amount that left through fixed and exposed particles */
    double rounding;             /* amount created by rounding c to a float CD_REAL (else 0) */
    double cg_tol;               /* implicit steps: relative residual of the CG solve (1e-12) */
    int cg_max_iter;             /* implicit steps: most CG iterations per step (10000) */
    int max_substeps;            /* most Euler sub-steps (cd_advance) or RKL2 stages that one
                                    call may start (1000000) */
    int last_iterations;         /* CG iterations (implicit), stages (RKL2) or sub-steps
                                    (cd_advance with Euler) of the last call */
} cd_system;

/* What a host reads back (cd_get_stats). */
typedef struct cd_stats {
    double held;                 /* amount held by the non-fixed particles, sum of m_i c_i */
    double released;             /* s.released */
    double rounding;             /* s.rounding */
    double total;                /* held + released - rounding: the initial amount, constant
                                    over a run to round-off */
    double dt_max;               /* s.dt_max */
    int last_iterations;         /* s.last_iterations */
} cd_stats;

/* The exposure of a sample whose bonds break (cd_expose_surface, cd_open_links).
   k_env, role and g are the arrays the system's views point at, writable here:
   the steps never write them, so the views stay const. */
typedef struct cd_exposure {
    const cd_real *k_surface;    /* per particle: conductance to the outside of the intact
                                    sample (>= 0); NULL: 0 */
    const cd_real *open_i;       /* per link: conductance opening it adds to k_env of its
                                    particle i (>= 0); NULL: open_all */
    const cd_real *open_j;       /* per link: the same for its particle j; NULL: open_all */
    cd_real open_all;            /* (0) */
    cd_real *k_env;              /* = s.p.k_env */
    unsigned char *role;         /* = s.p.role */
    cd_real *g;                  /* = s.l.g (cd_open_links only) */
} cd_exposure;

/* ---- defaults ------------------------------------------------------------------ */

/* An empty system: no particles, no links, unit measure and conductance. */
CD_FN cd_system cd_default_system(void) {
    cd_system s;
    memset(&s, 0, sizeof s);
    s.p.measure_all = 1;
    s.l.g_all = 1;
    s.cg_tol = 1e-12;
    s.cg_max_iter = 10000;
    s.max_substeps = 1000000;
    return s;
}

/* ---- small helpers ------------------------------------------------------------- */

/* True when cd_real is narrower than double, so that rounding a concentration
   can swallow a change (tracked in s->rounding). */
#define CD__NARROW (sizeof(cd_real) < sizeof(double))
#define CD__REAL_MAX (CD__NARROW ? (double)FLT_MAX : DBL_MAX)
#define CD__REAL_MIN (CD__NARROW ? (double)FLT_MIN : DBL_MIN)
#define CD__EPS (CD__NARROW ? (double)FLT_EPSILON : DBL_EPSILON)
#define CD__ALIGN 64 /* every sub-array of the work block starts at a multiple of this */

CD_FN int cd__finite(double v) { return v == v && v - v == 0; }

CD_FN cd_real cd__measure(const cd_particles *p, int i) {
    return p->measure ? p->measure[i] : p->measure_all;
}
CD_FN int cd__role(const cd_particles *p, int i) {
    return p->role ? (int)p->role[i] : (int)CD_FREE;
}
CD_FN int cd__fixed(const cd_particles *p, int i) { return p->role && p->role[i] == CD_FIXED; }
/* The owned particles: 0 .. cd__own(p) - 1; the ghosts after them (n_ghost
   is validated by every call, cd__check_views). */
CD_FN int cd__own(const cd_particles *p) { return p->n - p->n_ghost; }
/* Particle i is updated and books its release: owned and not fixed. */
CD_FN int cd__moves(const cd_particles *p, int i) { return i < cd__own(p) && !cd__fixed(p, i); }
CD_FN cd_real cd__k_env(const cd_particles *p, int i) {
    return p->role && p->role[i] == CD_EXPOSED ? p->k_env[i] : 0;
}

/* The next cd_real towards 0. */
CD_FN cd_real cd__next_down(cd_real v) {
    return CD__NARROW ? (cd_real)nextafterf((float)v, 0.0f) : (cd_real)nextafter((double)v, 0.0);
}

/* h lowered until it is not above limit (h - h eps, twice at most; the next
   value down where h eps underflows). */
CD_FN cd_real cd__not_above(cd_real h, double limit) {
    while ((double)h > limit) {
        cd_real next = (cd_real)((double)h - (double)h * CD__EPS);
        h = next < h ? next : cd__next_down(h);
    }
    return h;
}

/* The largest cd_real value not above x >= 0, as a double (inf stays inf):
   a limit that a cast of any dt <= it to cd_real never rounds above. */
CD_FN double cd__round_down(double x) {
    if (!(x < HUGE_VAL)) return x;
    if (x >= CD__REAL_MAX) return CD__REAL_MAX;
    return (double)cd__not_above((cd_real)x, x);
}

/* ---- vectors, blocks and threads --------------------------------------------- */

/* The link kernel processes runs of particles that share their pattern of
   links CD__W at a time, in a vector of cd_real (GCC and clang vector
   extensions, CD_SIMD_BYTES wide; a single cd_real without them). Every
   operation on it is elementwise IEEE arithmetic, so a particle's result has
   the same bits in any lane as alone. */
#if CD_SIMD_BYTES > 0
typedef cd_real cd__vec __attribute__((vector_size(CD_SIMD_BYTES)));
/* the same, at any address of a cd_real (a vector of cd_real may access
   cd_real objects: it aliases its element type, and nothing else) */
typedef cd_real cd__vecu __attribute__((vector_size(CD_SIMD_BYTES), aligned(sizeof(cd_real))));
#else
typedef cd_real cd__vec;
typedef cd_real cd__vecu;
#endif
#define CD__W ((int)(sizeof(cd__vec) / sizeof(cd_real)))

CD_FN cd__vec cd__vload(const cd_real *p) { return *(const cd__vecu *)(const void *)p; }
CD_FN void cd__vstore(cd_real *p, cd__vec v) { *(cd__vecu *)(void *)p = v; }
CD_FN cd__vec cd__vzero(void) {
    cd__vec v;
    memset(&v, 0, sizeof v);
    return v;
}

/* Particles per block: the unit of the threads' work and of every sum a step
   forms (per block in index order, then the blocks in order), so that no
   result depends on the number of threads. */
#define CD__BLOCK 4096
/* Euler copies the old concentrations this many particles at a time ahead of
   the particles it updates (cd__euler_block). */
#define CD__CHUNK 256
/* Most Euler sub-steps of cd_advance per pass over memory (cd__deep). */
#ifndef CD_EULER_DEPTH
#define CD_EULER_DEPTH 4
#endif
#if CD_EULER_DEPTH < 1
#error "CD_EULER_DEPTH must be at least 1"
#endif

CD_FN int cd__blocks(int n) { return n / CD__BLOCK + (n % CD__BLOCK != 0); }
CD_FN int cd__block_end(int n, int b) { return n - b * CD__BLOCK > CD__BLOCK ? (b + 1) * CD__BLOCK : n; }

/* What one block of a pass adds up. */
typedef struct cd__part {
    double sum[4];               /* four partial sums over i mod 4 */
    int count;                   /* Euler: amounts booked for the non-free particles */
    int status;                  /* a fault met in the block (the last one) */
    int bad, bad_each;           /* a value that is not finite; in released_each */
} cd__part;

/* The block sums in order. */
CD_FN double cd__sum_parts(const cd__part *pt, int nb, int k) {
    double sum = 0;
    int b;
    for (b = 0; b < nb; ++b) sum += pt[b].sum[k];
    return sum;
}

/* ---- the work block ------------------------------------------------------------
   It holds, from its start, the link rows that cd_prepare builds when there
   are links (cd__rows: every particle's links in link order, as runs of
   consecutive particles that share their pattern), then the scratch of the
   calls: the per-block sums and the step's arrays of n reals, or what
   cd_check, cd_stable_dt, the row build and the exposure calls use. */

/* count elements of size bytes, rounded up to CD__ALIGN; *ok = 0 on overflow. */
CD_FN size_t cd__span(size_t count, size_t size, int *ok) {
    size_t max = (size_t)-1;
    if (size > 0 && count > (max - (CD__ALIGN - 1)) / size) {
        *ok = 0;
        return 0;
    }
    return (count * size + (CD__ALIGN - 1)) / CD__ALIGN * CD__ALIGN;
}
CD_FN size_t cd__sum(size_t a, size_t b, int *ok) {
    if (a > (size_t)-1 - b) *ok = 0;
    return *ok ? a + b : 0;
}
CD_FN size_t cd__times(size_t k, size_t a, int *ok) {
    if (k > 0 && a > (size_t)-1 / k) *ok = 0;
    return *ok ? k * a : 0;
}
CD_FN size_t cd__max(size_t a, size_t b) { return a > b ? a : b; }

/* A run: particles i0 .. i0 + len - 1 whose d links have the same offsets
   j - i and the same grouping (entries e0 .. e0 + d - 1 of the rows). The
   conductance (per link) of entry e of particle i0 + t is at gof[e0 + e] + t
   of the conductance copy (cd__rows_gc). Short form (cd__short): up to three
   single links, then one group of up to three; last = where the last group
   starts. */
typedef struct cd__run {
    int i0, len, d, e0;
    int last, short_form;
} cd__run;

/* The link rows' header, at the start of the block: the views they were
   built from, their counts and where their arrays are (bytes from the
   block's start). The steps use them only for the same views. */
typedef struct cd__rows {
    unsigned long magic;         /* CD__ROWS_MAGIC once built */
    const int *li, *lj;
    const cd_real *g, *measure;
    int n, nl, band, nruns, nent;
    int list;                    /* the runs are short: the kernels read the link list (cd__rows_kernel) */
    size_t runs, off, cont, gc, gof, inv, bmap, end;
} cd__rows;
#define CD__ROWS_MAGIC 0xcd0d1ff5UL

/* Where the rows' arrays go for the present counts (end = their total, 0
   without links or beyond int entries). runs: up to n; entries (off: j - i;
   cont: the link continues its predecessor's group): up to 2 links; the
   conductance copy: 2 links; 1/measure: n (both used only when l.g and
   p.measure are set, reserved always: the size depends on the counts
   alone); gof: where each entry's conductances start in the copy (2
   links); bmap: the run holding each block's first particle. */
CD_FN void cd__rows_plan(const cd_system *s, cd__rows *r, int *ok) {
    size_t n = (size_t)s->p.n, e = 2 * (size_t)s->l.n, at;
    memset(r, 0, sizeof *r);
    if (s->l.n == 0 || s->p.n == 0 || e > (size_t)INT_MAX) return;
    at = cd__span(1, sizeof(cd__rows), ok);
    r->runs = at;
    at = cd__sum(at, cd__span(n, sizeof(cd__run), ok), ok);
    r->off = at;
    at = cd__sum(at, cd__span(e, sizeof(int), ok), ok);
    r->cont = at;
    at = cd__sum(at, cd__span(e, 1, ok), ok);
    r->gc = at;
    at = cd__sum(at, cd__span(e, sizeof(cd_real), ok), ok);
    r->gof = at;
    at = cd__sum(at, cd__span(e, sizeof(int), ok), ok);
    r->inv = at;
    at = cd__sum(at, cd__span(n, sizeof(cd_real), ok), ok);
    r->bmap = at;
    at = cd__sum(at, cd__span((size_t)cd__blocks(s->p.n) + 1, sizeof(int), ok), ok);
    r->end = *ok ? at : 0;
}
CD_FN size_t cd__rows_bytes(const cd_system *s, int *ok) {
    cd__rows r;
    cd__rows_plan(s, &r, ok);
    return r.end;
}

/* One sub-array of n reals (the unit of every step's scratch). */
CD_FN size_t cd__reals_span(const cd_system *s, int *ok) {
    return cd__span((size_t)s->p.n, sizeof(cd_real), ok);
}
CD_FN size_t cd__parts_span(const cd_system *s, int *ok) {
    return cd__span((size_t)cd__blocks(s->p.n), sizeof(cd__part), ok);
}
/* cd_prepare, cd_stable_dt and cd_open_links: n doubles of row sums. */
CD_FN size_t cd__sums_need(const cd_system *s, int *ok) {
    return cd__span((size_t)s->p.n, sizeof(double), ok);
}
/* cd_check's duplicate test: start (n + 1), partner (links), mark (n) ints. */
CD_FN size_t cd__check_need(const cd_system *s, int *ok) {
    size_t n = (size_t)s->p.n, b;
    if (s->l.n == 0) return 0;
    b = cd__sum(cd__span(n + 1, sizeof(int), ok), cd__span((size_t)s->l.n, sizeof(int), ok), ok);
    return cd__sum(b, cd__span(n, sizeof(int), ok), ok);
}
/* The row build: start (n + 1) and every particle's links (2 links) ints. */
CD_FN size_t cd__build_need(const cd_system *s, int *ok) {
    if (s->l.n == 0) return 0;
    return cd__sum(cd__span((size_t)s->p.n + 1, sizeof(int), ok), cd__span(2 * (size_t)s->l.n, sizeof(int), ok), ok);
}
/* Sub-arrays of n reals a step of the method uses; -1 for an unknown method. */
CD_FN int cd__step_arrays(const cd_system *s, cd_method method) {
    switch (method) {
    case CD_EULER: return 2;                                /* old c, the amounts released */
    case CD_RKL2: return s->p.released_each ? 8 : 5;        /* 5, and 3 for the release per particle */
    case CD_BACKWARD_EULER: case CD_CRANK_NICOLSON: return 6; /* x, r, z, d, q, diag */
    default: return -1;
    }
}
CD_FN size_t cd__step_need(const cd_system *s, cd_method method, int *ok) {
    int k = cd__step_arrays(s, method);
    if (k < 0) {
        *ok = 0;
        return 0;
    }
    return cd__sum(cd__parts_span(s, ok), cd__times((size_t)k, cd__reals_span(s, ok), ok), ok);
}

/* The scratch, after the rows of the present views. Rows built in the same
   block for other views (a block shared by two systems) that reach into it
   are marked stale first: their arrays are about to be overwritten (without
   links the scratch starts at the header itself). The header is read only
   once the system is prepared (cd_prepare wrote it, or marked it stale);
   before, it is marked stale unread. */
CD_FN char *cd__scratch(const cd_system *s) {
    int ok = 1;
    size_t at = cd__rows_bytes(s, &ok);
    cd__rows *r = (cd__rows *)s->work;
    if (!s->work) return NULL; /* a block of 0 bytes (nothing to hold): no scratch */
    if (at >= sizeof(cd__rows)) {
        if (!(s->dt_max > 0)) r->magic = 0;
        else if (r->magic == CD__ROWS_MAGIC && r->end > at) r->magic = 0;
    }
    return (char *)s->work + at;
}
CD_FN cd__part *cd__parts(const cd_system *s) { return (cd__part *)(void *)cd__scratch(s); }
/* Sub-array k of n reals of a step, after the block sums. */
CD_FN cd_real *cd__reals(const cd_system *s, int k) {
    int ok = 1;
    char *b = cd__scratch(s);
    return b ? (cd_real *)(void *)(b + cd__parts_span(s, &ok) + (size_t)k * cd__reals_span(s, &ok)) : NULL;
}

CD_FN int cd__check_views(const cd_system *s) {
    if (!s) return CD_ERR_INVALID_ARGUMENT;
    if (s->p.n < 0 || s->l.n < 0) return CD_ERR_INVALID_ARGUMENT;
    if (s->p.n > 0 && !s->p.c) return CD_ERR_INVALID_ARGUMENT;
    if (s->l.n > 0 && (!s->l.i || !s->l.j)) return CD_ERR_INVALID_ARGUMENT;
    if (s->p.n_ghost < 0 || s->p.n_ghost > s->p.n) return CD_ERR_GHOST;
    return CD_OK;
}

/* The host's hooks (s.comm): v combined over the ranks, the ghost entries of
   v filled; nothing to do on one rank (NULL hooks). */
CD_FN int cd__reduce(const cd_system *s, double *v, int n, int op) {
    if (!s->comm.reduce) return CD_OK;
    return s->comm.reduce(s->comm.ctx, v, n, op) == 0 ? CD_OK : CD_ERR_HOOK;
}
CD_FN int cd__halo(const cd_system *s, cd_real *v) {
    if (!s->comm.halo || s->p.n_ghost == 0) return CD_OK;
    return s->comm.halo(s->comm.ctx, v) == 0 ? CD_OK : CD_ERR_HOOK;
}

/* With a reduce hook, the ranks agree on a collective call's local status st
   (checked before any other hook of the call) and, when count is not NULL,
   on its sub-step or stage count, in one reduce: every rank gets the most
   negative status (the codes are negative) and the largest count, which
   must not exceed the least s->max_substeps (else CD_ERR_TOO_MUCH_WORK).
   Without a reduce hook, st as given. */
CD_FN int cd__agree(const cd_system *s, int st, double *count) {
    double v[3];
    if (!s || !s->comm.reduce) return st;
    v[0] = -(double)st;
    v[1] = count && st == CD_OK ? *count : 0;
    v[2] = -(double)s->max_substeps;
    if (cd__reduce(s, v, 3, CD_REDUCE_MAX) != CD_OK) return CD_ERR_HOOK;
    if (v[0] > 0) return -(int)v[0];
    if (count) {
        if (!(v[1] <= -v[2])) return CD_ERR_TOO_MUCH_WORK;
        *count = v[1];
    }
    return CD_OK;
}

/* The settings a call uses: the work limit, and the CG ones when cg is set. */
CD_FN int cd__check_settings(const cd_system *s, int cg) {
    if (s->max_substeps < 1) return CD_ERR_BAD_SETTING;
    if (cg && (!(s->cg_tol > 0) || !(s->cg_tol < HUGE_VAL) || s->cg_max_iter < 0)) return CD_ERR_BAD_SETTING;
    return CD_OK;
}

/* Bytes of s.work that cd_check, cd_prepare, cd_stable_dt, the exposure calls
   and every step of the method need for the present counts (and for RKL2,
   whether released_each is set). 0 for a NULL system, negative counts, an unknown
   method or a size beyond size_t, and for an empty system, which needs
   none. */
CD_FN size_t cd_work_bytes(const cd_system *s, cd_method method) {
    size_t need;
    int ok = 1;
    if (!s || s->p.n < 0 || s->l.n < 0) return 0;
    if (s->p.n == 0 && s->l.n == 0) return 0;
    need = cd__max(cd__check_need(s, &ok), cd__sums_need(s, &ok));
    need = cd__max(need, cd__build_need(s, &ok));
    need = cd__max(need, cd__step_need(s, method, &ok));
    need = cd__sum(cd__rows_bytes(s, &ok), need, &ok);
    return ok ? need : 0;
}

/* CD_OK when the block holds what cd_work_bytes(s, method) says: every call
   compares with the size function, the calls without a method (cd_check,
   cd_prepare, the exposure) with its smallest value, that of CD_EULER. */
CD_FN int cd__work_status(const cd_system *s, cd_method method) {
    size_t need = cd_work_bytes(s, method);
    if (need == 0) return s->p.n == 0 && s->l.n == 0 ? CD_OK : CD_ERR_WORK_SIZE; /* 0: beyond size_t */
    if (!s->work || s->work_bytes < need) return CD_ERR_WORK_SIZE;
    if ((uintptr_t)s->work % sizeof(double) != 0) return CD_ERR_INVALID_ARGUMENT;
    return CD_OK;
}

/* ---- checks ----------------------------------------------------------------- */

/* A measure's own faults: not finite, not positive, or so small that 1/m overflows. */
CD_FN int cd__check_measure(cd_real m) {
    if (!cd__finite((double)m)) return CD_ERR_NON_FINITE;
    if (!(m > 0)) return CD_ERR_BAD_MEASURE;
    if ((double)m < CD__REAL_MIN) return CD_ERR_TINY_MEASURE;
    return CD_OK;
}

/* An exposed particle's environment: present, finite, k_env >= 0. */
CD_FN int cd__check_env(const cd_particles *p, int i) {
    if (!p->k_env || !p->c_env) return CD_ERR_NO_ENVIRONMENT;
    if (!cd__finite((double)p->k_env[i]) || !cd__finite((double)p->c_env[i])) return CD_ERR_NON_FINITE;
    if (p->k_env[i] < 0) return CD_ERR_NEGATIVE_CONDUCTANCE;
    return CD_OK;
}

/* Per-particle part of cd_check: roles, measures, concentrations, environment,
   the per-particle release. */
CD_FN int cd__check_particles(const cd_particles *p, long *where) {
    int i, st;
    for (i = 0; i < p->n; ++i) {
        int r = cd__role(p, i);
        *where = i;
        if (r != CD_FREE && r != CD_FIXED && r != CD_EXPOSED) return CD_ERR_BAD_ROLE;
        if ((st = cd__check_measure(cd__measure(p, i))) != CD_OK) return st;
        if (!cd__finite((double)p->c[i])) return CD_ERR_NON_FINITE;
        if (p->released_each && !cd__finite(p->released_each[i])) return CD_ERR_NON_FINITE;
        if (r == CD_EXPOSED && (st = cd__check_env(p, i)) != CD_OK) return st;
    }
    return CD_OK;
}

/* A conductance's own faults. */
CD_FN int cd__check_g(cd_real g) {
    if (!cd__finite((double)g)) return CD_ERR_NON_FINITE;
    return g < 0 ? CD_ERR_NEGATIVE_CONDUCTANCE : CD_OK;
}

/* Per-link part of cd_check (and of cd_prepare): ranges, self links, links
   between two ghosts (those from own on), conductances. */
CD_FN int cd__check_links(const cd_links *l, int n, int own, long *where) {
    int k, st;
    if (!l->g && (st = cd__check_g(l->g_all)) != CD_OK) {
        *where = -1;
        return st;
    }
    for (k = 0; k < l->n; ++k) {
        int a = l->i[k], b = l->j[k];
        *where = k;
        if (a < 0 || a >= n || b < 0 || b >= n) return CD_ERR_INDEX_RANGE;
        if (a == b) return CD_ERR_SELF_LINK;
        if (a >= own && b >= own) return CD_ERR_GHOST;
        if (l->g && (st = cd__check_g(l->g[k])) != CD_OK) return st;
    }
    return CD_OK;
}

CD_FN int cd__lo(const cd_links *l, int k) { return l->i[k] < l->j[k] ? l->i[k] : l->j[k]; }
CD_FN int cd__hi(const cd_links *l, int k) { return l->i[k] < l->j[k] ? l->j[k] : l->i[k]; }

/* The last link that joins a and b (the later one of a duplicate pair). */
CD_FN long cd__last_link(const cd_links *l, int a, int b) {
    int k;
    for (k = l->n - 1; k > 0; --k)
        if (cd__lo(l, k) == a && cd__hi(l, k) == b) break;
    return k;
}

/* Duplicate pairs, in O(n + links): bucket every link under its smaller
   particle (a compressed adjacency), then mark the larger partners bucket by
   bucket. Links must already be in range and not self links. Scratch: the
   work block (cd__check_need). */
CD_FN int cd__check_duplicates(const cd_system *s, long *where) {
    const cd_links *l = &s->l;
    int ok = 1, n = s->p.n, a, k, e;
    int *start = (int *)(void *)cd__scratch(s);
    int *partner = (int *)(void *)((char *)start + cd__span((size_t)n + 1, sizeof(int), &ok));
    int *mark = (int *)(void *)((char *)partner + cd__span((size_t)l->n, sizeof(int), &ok));
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < l->n; ++k) start[cd__lo(l, k) + 1]++;
    for (a = 0; a < n; ++a) start[a + 1] += start[a];
    for (k = 0; k < l->n; ++k) partner[start[cd__lo(l, k)]++] = cd__hi(l, k); /* start runs ahead ... */
    for (a = n; a > 0; --a) start[a] = start[a - 1];                         /* ... and is shifted back */
    start[0] = 0;
    for (a = 0; a < n; ++a) mark[a] = -1;
    for (a = 0; a < n; ++a)
        for (e = start[a]; e < start[a + 1]; ++e) {
            if (mark[partner[e]] == a) {
                *where = cd__last_link(l, a, partner[e]);
                return CD_ERR_DUPLICATE_LINK;
            }
            mark[partner[e]] = a;
        }
    return CD_OK;
}

/* Full validation of a system's inputs and settings: one status per fault,
   *where (if not NULL) the offending particle or link index, -1 when the
   fault is not at an index (g_all, measure_all, a NULL array, a setting,
   the work block). Uses the work block for the duplicate test; writes
   nothing else. */
CD_FN int cd_check(const cd_system *s, long *where) {
    long w = -1;
    int st = cd__check_views(s);
    if (st == CD_OK) st = cd__check_settings(s, 1);
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st == CD_OK && s->p.n > 0 && !s->p.measure && !cd__finite((double)s->p.measure_all))
        st = CD_ERR_NON_FINITE;
    if (st == CD_OK) st = cd__check_particles(&s->p, &w);
    if (st == CD_OK) st = cd__check_links(&s->l, s->p.n, cd__own(&s->p), &w);
    if (st == CD_OK && s->l.n > 0) st = cd__check_duplicates(s, &w);
    if (where) *where = st == CD_OK ? -1 : w;
    return st;
}

/* ---- the stability limit --------------------------------------------------------- */

/* d[i] = the sum of the conductances of non-fixed particle i (its links, then
   k_env when exposed), in double; validates on the way what it reads (link
   ranges and conductances, roles, measures, environment). Duplicates and
   concentrations are cd_check's. */
CD_FN int cd__row_sums(const cd_system *s, double *d) {
    const cd_particles *p = &s->p;
    const cd_links *l = &s->l;
    long w;
    int i, k, st = cd__check_links(l, p->n, cd__own(p), &w);
    if (st) return st;
    for (i = 0; i < p->n; ++i) d[i] = 0;
    for (k = 0; k < l->n; ++k) {
        double g = (double)(l->g ? l->g[k] : l->g_all);
        d[l->i[k]] += g;
        d[l->j[k]] += g;
    }
    for (i = 0; i < p->n; ++i) {
        int r = cd__role(p, i);
        if (r != CD_FREE && r != CD_FIXED && r != CD_EXPOSED) return CD_ERR_BAD_ROLE;
        if ((st = cd__check_measure(cd__measure(p, i))) != CD_OK) return st;
        if (r != CD_EXPOSED) continue;
        if (!p->k_env || !p->c_env) return CD_ERR_NO_ENVIRONMENT;
        if ((st = cd__check_g(p->k_env[i])) != CD_OK) return st;
        d[i] += (double)p->k_env[i];
    }
    return CD_OK;
}

/* The limit from the row sums: min over owned non-fixed particles of
   m_i / d_i (HUGE_VAL when nothing exchanges; a ghost's row is not all
   here). A row sum beyond the double range makes its limit 0. */
CD_FN double cd__limit(const cd_system *s, const double *d) {
    double dt = HUGE_VAL;
    int i;
    for (i = 0; i < cd__own(&s->p); ++i) {
        double m = (double)cd__measure(&s->p, i);
        if (cd__fixed(&s->p, i) || !(d[i] > 0)) continue;
        if (m / d[i] < dt) dt = m / d[i];
    }
    return dt;
}

/* The largest dt for which the explicit step stays a convex combination:
   min over non-fixed particles of m_i / (sum of its conductances + k_env), in
   double (HUGE_VAL when nothing exchanges). Validates what it reads (as
   cd_prepare); CD_ERR_NO_STABLE_STEP when no positive step of the real type
   is below it. Uses the work block. */
CD_FN int cd__stable_dt(const cd_system *s, double *dt, int global) {
    double v;
    int st = cd__check_views(s);
    if (st == CD_OK && !dt) st = CD_ERR_INVALID_ARGUMENT;
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st == CD_OK) st = cd__row_sums(s, (double *)(void *)cd__scratch(s));
    if (global && s && s->comm.reduce) { /* the ranks' statuses and the least limit over them */
        double w[2];
        w[0] = -(double)st;
        w[1] = st == CD_OK ? -cd__limit(s, (const double *)(void *)cd__scratch(s)) : -HUGE_VAL;
        if (cd__reduce(s, w, 2, CD_REDUCE_MAX) != CD_OK) return CD_ERR_HOOK;
        if (w[0] > 0) return -(int)w[0];
        v = w[1];
    } else {
        if (st) return st;
        v = -cd__limit(s, (const double *)(void *)cd__scratch(s));
    }
    if (!(cd__round_down(-v) > 0)) return CD_ERR_NO_STABLE_STEP;
    *dt = -v;
    return CD_OK;
}
/* With a reduce hook, the least over the ranks (every rank calls it). */
CD_FN int cd_stable_dt(const cd_system *s, double *dt) { return cd__stable_dt(s, dt, 1); }

/* ---- the link rows --------------------------------------------------------------
   cd_prepare lists every particle's links in link order (its row) and groups
   consecutive particles whose rows have the same offsets j - i and the same
   grouping into runs. A particle's amount summed from its own row takes
   exactly the additions of cd__link_amounts (below), in the same order and
   grouping, so the rows give the same bits as the link list: a particle at
   a time (each thread sums its own particles: no two threads add into one
   place), or a run of particles at a time in vectors. */

/* Entry code of a link in a particle's row: k on the side i of link k, ~k on
   the side j. The neighbour it names, and whether it continues the group of
   the entry before it (both on the side i of consecutive links: the run of
   links with the same first particle that cd__link_amounts sums in a
   register before adding it). */
CD_FN int cd__entry_other(const cd_links *l, int code) { return code >= 0 ? l->j[code] : l->i[~code]; }
CD_FN int cd__entry_cont(const int *ent, int e, int first) {
    return e > first && ent[e] >= 0 && ent[e - 1] >= 0 && ent[e] == ent[e - 1] + 1;
}

/* Particle i's row has the offsets and grouping of particle i - 1's. */
CD_FN int cd__same_pattern(const cd_links *l, const int *start, const int *ent, int i) {
    int d = start[i + 1] - start[i], e;
    if (d != start[i] - start[i - 1]) return 0;
    for (e = 0; e < d; ++e) {
        int a = start[i] + e, b = start[i - 1] + e;
        if (cd__entry_other(l, ent[a]) - i != cd__entry_other(l, ent[b]) - (i - 1)) return 0;
        if (cd__entry_cont(ent, a, start[i]) != cd__entry_cont(ent, b, start[i - 1])) return 0;
    }
    return 1;
}

/* The short form: up to three single links, then one group of up to three
   (every particle of the hexagonal packings' inner rows); *last = where the
   last group starts. */
CD_FN int cd__short_form(const unsigned char *cont, int d, int *last) {
    int e, l = 0;
    for (e = 0; e < d; ++e)
        if (!cont[e]) l = e;
    *last = l;
    if (d < 1 || l > 3 || d - l > 3) return 0;
    for (e = 0; e < l; ++e)
        if (cont[e]) return 0;
    return 1;
}

/* The entries of every particle's row in link order: start (n + 1) and ent
   (2 links), in the scratch after the rows. */
CD_FN void cd__rows_entries(const cd_system *s, int *start, int *ent) {
    const cd_links *l = &s->l;
    int i, k, n = s->p.n;
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < l->n; ++k) {
        start[l->i[k] + 1]++;
        start[l->j[k] + 1]++;
    }
    for (i = 0; i < n; ++i) start[i + 1] += start[i];
    for (k = 0; k < l->n; ++k) {
        ent[start[l->i[k]]++] = k; /* start runs ahead ... */
        ent[start[l->j[k]]++] = ~k;
    }
    for (i = n; i > 0; --i) start[i] = start[i - 1]; /* ... and is shifted back */
    start[0] = 0;
}

/* The rows pay for themselves in their vector loops: runs in the short form
   of at least CD__RUN_MIN particles. Anywhere else a particle sums its row
   one entry at a time, each link twice (once per side) and each run's
   entries checked where it is used, which costs about three times the link
   list's instructions per link (a random packing: runs of one particle).
   The rows are short (1: the link list) unless such runs hold at least half
   of the entries. */
#define CD__RUN_MIN (4 * CD__W)
CD_FN int cd__rows_short(const cd__run *runs, int nruns, int nent) {
    double vec = 0;
    int q;
    for (q = 0; q < nruns; ++q)
        if (runs[q].short_form && runs[q].len >= CD__RUN_MIN) vec += (double)runs[q].d * runs[q].len;
    return !(2 * vec >= (double)nent);
}

/* The runs: one per change of pattern, with their entries and the band
   (the largest |j - i|), and whether they are short. */
CD_FN void cd__rows_runs(const cd_system *s, cd__rows *r, const int *start, const int *ent) {
    char *base = (char *)s->work;
    cd__run *runs = (cd__run *)(void *)(base + r->runs);
    int *off = (int *)(void *)(base + r->off), i, e;
    unsigned char *cont = (unsigned char *)(base + r->cont);
    r->nruns = 0;
    r->nent = 0;
    r->band = 0;
    for (i = 0; i < s->p.n; ++i) {
        cd__run *q = &runs[r->nruns];
        if (i > 0 && cd__same_pattern(&s->l, start, ent, i)) {
            runs[r->nruns - 1].len++;
            continue;
        }
        q->i0 = i;
        q->len = 1;
        q->d = start[i + 1] - start[i];
        q->e0 = r->nent;
        for (e = 0; e < q->d; ++e) {
            int o = cd__entry_other(&s->l, ent[start[i] + e]) - i;
            off[q->e0 + e] = o;
            cont[q->e0 + e] = (unsigned char)cd__entry_cont(ent, start[i] + e, start[i]);
            if (o > r->band) r->band = o;
            if (-o > r->band) r->band = -o;
        }
        q->short_form = cd__short_form(cont + q->e0, q->d, &q->last);
        r->nent += q->d;
        r->nruns++;
    }
    r->list = cd__rows_short(runs, r->nruns, r->nent);
}

/* The conductance copy. Each link's conductance is read from both of its
   particles' rows; stored once, the pass reads it from memory once (the
   second read, band particles later, finds it in the cache). Planes do
   that: plane o holds the conductance of every link k with j - i = o at
   base + i - amin, so an entry whose links are all on the side i (offset
   o) reads it at base + p - amin for its particle p, one whose links are
   all on the side j (offset -o) at base + p - o - amin: in both, stride 1
   along the run. A plane is used where at least half its span holds links
   (the hexagonal packings: nearly all), up to CD__PLANES of them; any
   other entry gets its own copy (len reals). When the planes and copies do
   not fit the 2 links reals reserved, or two links land on one place of a
   plane (duplicates) with different values, every entry gets its own copy
   (2 links reals exactly). Either way entry e of particle i0 + t of a run
   reads gc[gof[e0 + e] + t] == g of its link, bit for bit. */
#define CD__PLANES 16
typedef struct cd__plane {
    int o, amin, amax, used;
    size_t count, base;
} cd__plane;

/* The plane of offset o, or -1. */
CD_FN int cd__plane_of(const cd__plane *pl, int np, int o) {
    int k;
    for (k = 0; k < np; ++k)
        if (pl[k].o == o) return pl[k].used ? k : -1;
    return -1;
}

/* The planes of the links' offsets (the first CD__PLANES offsets met), their
   spans and bases; returns their total size. */
CD_FN size_t cd__planes_plan(const cd_links *l, cd__plane *pl, int *np) {
    size_t at = 0;
    int k, m = 0, last = 0;
    *np = 0;
    for (k = 0; k < l->n; ++k) {
        int o = l->j[k] - l->i[k], a = l->i[k];
        if (*np == 0 || pl[last].o != o) {
            for (m = 0; m < *np && pl[m].o != o; ++m) {}
            if (m == *np) {
                if (*np == CD__PLANES) continue;
                pl[m].o = o; pl[m].amin = a; pl[m].amax = a; pl[m].count = 0; ++*np;
            }
            last = m;
        }
        if (a < pl[last].amin) pl[last].amin = a;
        if (a > pl[last].amax) pl[last].amax = a;
        pl[last].count++;
    }
    for (m = 0; m < *np; ++m) {
        size_t span = (size_t)(pl[m].amax - pl[m].amin) + 1;
        pl[m].used = span <= 2 * pl[m].count;
        pl[m].base = at;
        if (pl[m].used) at += span;
    }
    return at;
}

/* The plane that holds entry e of run q (all its links on one side and that
   side's offset has a plane), -1 if none; *at = the place of its particle
   i0's conductance there. */
CD_FN int cd__entry_plane(const cd__plane *pl, int np, const cd__run *q, int e, int o, const int *start,
                          const int *ent, size_t *at) {
    int t, side = ent[start[q->i0] + e] >= 0, k;
    for (t = 1; t < q->len; ++t)
        if ((ent[start[q->i0 + t] + e] >= 0) != side) return -1;
    k = cd__plane_of(pl, np, side ? o : -o);
    if (k < 0) return -1;
    *at = pl[k].base + (size_t)((side ? q->i0 : q->i0 + o) - pl[k].amin);
    return k;
}

/* Fills gof and the copy, with planes when planes is set; 0 when the planes
   do not fit or do not hold every entry's conductances (then nothing read
   from gc is valid: the caller fills it again without planes). */
CD_FN int cd__rows_gc(const cd_system *s, cd__rows *r, const int *start, const int *ent, int planes) {
    char *base = (char *)s->work;
    const cd__run *runs = (const cd__run *)(const void *)(base + r->runs);
    const int *off = (const int *)(const void *)(base + r->off);
    cd_real *gc = (cd_real *)(void *)(base + r->gc);
    int *gof = (int *)(void *)(base + r->gof), q, e, t, np = 0, k;
    size_t cap = 2 * (size_t)s->l.n, at = 0, own, in_planes;
    cd__plane pl[CD__PLANES];
    if (planes) at = cd__planes_plan(&s->l, pl, &np);
    if (at > cap) return 0;
    in_planes = at; /* the own copies come after the planes */
    for (q = 0; q < r->nruns; ++q) /* where each entry reads */
        for (e = 0; e < runs[q].d; ++e) {
            if (cd__entry_plane(pl, np, &runs[q], e, off[runs[q].e0 + e], start, ent, &own) >= 0) {
                gof[runs[q].e0 + e] = (int)own;
                continue;
            }
            if (at > cap || (size_t)runs[q].len > cap - at) return 0;
            gof[runs[q].e0 + e] = (int)at;
            at += (size_t)runs[q].len;
        }
    for (k = 0; k < s->l.n; ++k) { /* the planes, then the own copies */
        int m = cd__plane_of(pl, np, s->l.j[k] - s->l.i[k]);
        if (m >= 0) gc[pl[m].base + (size_t)(s->l.i[k] - pl[m].amin)] = s->l.g[k];
    }
    for (q = 0; q < r->nruns; ++q)
        for (e = 0; e < runs[q].d; ++e) {
            int in_plane = (size_t)gof[runs[q].e0 + e] < in_planes;
            for (t = 0; t < runs[q].len; ++t) {
                int code = ent[start[runs[q].i0 + t] + e];
                const cd_real *g = &s->l.g[code >= 0 ? code : ~code];
                cd_real *dst = &gc[(size_t)gof[runs[q].e0 + e] + (size_t)t];
                if (!in_plane) *dst = *g;
                else if (memcmp(dst, g, sizeof *g) != 0) return 0;
            }
        }
    return 1;
}

/* The conductance copy, 1/measure, and the run holding each block's first
   particle. */
CD_FN void cd__rows_rest(const cd_system *s, cd__rows *r, const int *start, const int *ent) {
    char *base = (char *)s->work;
    const cd__run *runs = (const cd__run *)(const void *)(base + r->runs);
    cd_real *inv = (cd_real *)(void *)(base + r->inv);
    int *bmap = (int *)(void *)(base + r->bmap), k, b, nb = cd__blocks(s->p.n);
    if (s->l.g && !cd__rows_gc(s, r, start, ent, 1)) cd__rows_gc(s, r, start, ent, 0);
    for (k = 0; s->p.measure && k < s->p.n; ++k) inv[k] = 1 / s->p.measure[k];
    for (b = 0, k = 0; b < nb; ++b) {
        while (runs[k].i0 + runs[k].len <= b * CD__BLOCK) ++k;
        bmap[b] = k;
    }
}

/* Builds the rows of the present views at the start of the work block (the
   links are valid: cd__row_sums checked them), with the scratch after them. */
CD_FN void cd__rows_build(cd_system *s) {
    cd__rows plan, *r = (cd__rows *)s->work;
    int ok = 1, *start, *ent;
    cd__rows_plan(s, &plan, &ok);
    if (plan.end == 0) return;
    start = (int *)(void *)((char *)s->work + plan.end);
    ent = (int *)(void *)((char *)start + cd__span((size_t)s->p.n + 1, sizeof(int), &ok));
    *r = plan;
    cd__rows_entries(s, start, ent);
    cd__rows_runs(s, r, start, ent);
    cd__rows_rest(s, r, start, ent);
    r->li = s->l.i;
    r->lj = s->l.j;
    r->g = s->l.g;
    r->measure = s->p.measure;
    r->n = s->p.n;
    r->nl = s->l.n;
    r->magic = CD__ROWS_MAGIC;
}

/* The rows, when the block holds rows built for the present views (the same
   counts and arrays); NULL otherwise, and the steps use the link list. */
CD_FN const cd__rows *cd__rows_of(const cd_system *s) {
    const cd__rows *r = (const cd__rows *)s->work;
    cd__rows plan;
    int ok = 1;
    cd__rows_plan(s, &plan, &ok);
    if (!(s->dt_max > 0) || plan.end == 0 || !s->work || s->work_bytes < plan.end || r->magic != CD__ROWS_MAGIC)
        return NULL;
    if (r->li != s->l.i || r->lj != s->l.j || r->g != s->l.g || r->measure != s->p.measure) return NULL;
    if (r->n != s->p.n || r->nl != s->l.n || r->end != plan.end || r->runs != plan.runs || r->off != plan.off ||
        r->cont != plan.cont || r->gc != plan.gc || r->gof != plan.gof || r->inv != plan.inv || r->bmap != plan.bmap)
        return NULL;
    if (r->nruns < 1 || r->nruns > r->n || r->nent < 0 || r->nent > 2 * r->nl || r->band < 0) return NULL;
    return r;
}

/* The link kernels (the Euler step, the rates of the other methods) take
   the rows r unless they are short and the step runs on one thread: the
   link list gives the same bits with fewer instructions there (the rows
   still split the work among several threads). */
CD_FN int cd__rows_kernel(const cd__rows *r) {
    if (!r) return 0;
#if defined(_OPENMP)
    if (omp_get_max_threads() > 1) return 1;
#endif
    return !r->list;
}

/* Computes s->dt_max: the limit rounded down to a cd_real value, and builds
   the link rows in the work block. Call again after changing links, g,
   measures, roles or k_env. On failure s->dt_max is left as it was. */
CD_FN int cd__prepare(cd_system *s, int global) {
    double dt = 0;
    int st = cd__stable_dt(s, &dt, global);
    if (st) return st;
    s->dt_max = cd__round_down(dt);
    cd__rows_build(s);
    return CD_OK;
}
CD_FN int cd_prepare(cd_system *s) { return cd__prepare(s, 1); }

/* ---- passes over the rows ------------------------------------------------------ */

/* What a pass reads: the rows, the concentrations its links read (src), dt
   and the conductances (the copy, or g_all). Particle i's concentration is
   src[i & mask]: mask -1 for an array of n, a power of two less one for the
   ring of a deep Euler pass (cd__deep), whose CD__CHUNK reals after the
   ring repeat its first ones, so that a stretch of up to CD__CHUNK
   particles reads contiguously from any place of it. */
typedef struct cd__pass {
    const cd__run *runs;
    const int *off, *gof, *bmap;
    const unsigned char *cont;
    const cd_real *gc, *src;     /* gc NULL: g_all for every link */
    size_t ng;                   /* conductances in the copy */
    cd_real dt, dtg;             /* dt, dt g_all */
    int n, nruns, nent, mask;
} cd__pass;

CD_FN void cd__pass_init(cd__pass *x, const cd_system *s, const cd__rows *r, const cd_real *src, cd_real dt) {
    const char *base = (const char *)s->work;
    x->runs = (const cd__run *)(const void *)(base + r->runs);
    x->off = (const int *)(const void *)(base + r->off);
    x->gof = (const int *)(const void *)(base + r->gof);
    x->cont = (const unsigned char *)(base + r->cont);
    x->bmap = (const int *)(const void *)(base + r->bmap);
    x->gc = s->l.g ? (const cd_real *)(const void *)(base + r->gc) : NULL;
    x->ng = s->l.g ? 2 * (size_t)s->l.n : 0;
    x->src = src;
    x->dt = dt;
    x->dtg = dt * s->l.g_all;
    x->n = s->p.n;
    x->nruns = r->nruns;
    x->nent = r->nent;
    x->mask = -1;
}

/* Run q of a pass covers particle i and stays inside the rows: its entries,
   its conductances and every neighbour of its particles in range (checked
   where a pass uses it, so that a work block changed between calls gives a
   status, never an access out of bounds). */
CD_FN int cd__run_ok(const cd__pass *x, int q, int i) {
    const cd__run *r;
    int e;
    if (q < 0 || q >= x->nruns) return 0;
    r = &x->runs[q];
    if (r->i0 < 0 || r->len < 1 || r->i0 > x->n - r->len || i < r->i0 || i - r->i0 >= r->len) return 0;
    if (r->d < 0 || r->e0 < 0 || r->e0 > x->nent - r->d) return 0;
    if (x->gc && (size_t)r->len > x->ng) return 0;
    for (e = 0; e < r->d; ++e) {
        int o = x->off[r->e0 + e];
        if (o < -r->i0 || o > x->n - r->len - r->i0) return 0;
        if (x->gc && (x->gof[r->e0 + e] < 0 || (size_t)x->gof[r->e0 + e] > x->ng - (size_t)r->len)) return 0;
    }
    return 1;
}

/* Particle i's amount from its row (in run q): the entries in link order,
   each group summed before it is added, as cd__link_amounts does. The
   amount that link k moves into particle i is dt g (src_j - src_i) on
   either side: the negation of the link's q = dt g (c_i - c_j) on the side i
   (IEEE subtraction and multiplication are exactly antisymmetric), q itself
   on the side j; the groups start from +0, which no total ever equals -0. */
CD_FN cd_real cd__gather(const cd__pass *x, const cd__run *q, int i) {
    const int *off = x->off + q->e0, *gof = x->gof + q->e0;
    const unsigned char *cont = x->cont + q->e0;
    const cd_real *gc = x->gc ? x->gc + (i - q->i0) : NULL;
    cd_real ci = x->src[i & x->mask], tot = 0, acc = 0;
    int e;
    for (e = 0; e < q->d; ++e) {
        cd_real f = (gc ? x->dt * gc[gof[e]] : x->dtg) * (x->src[(i + off[e]) & x->mask] - ci);
        if (!cont[e]) {
            tot += acc;
            acc = 0;
        }
        acc += f;
    }
    return tot + acc;
}

/* A run in the short form, from its particle p on: slot k of particle p + t
   reads s[k][t] (and, per link, the conductance g[k][t]); slots 0-2 are the
   single links, 3-5 the last group. A missing link reads the particle itself:
   its zero difference adds +0, which changes no sum. */
typedef struct cd__short {
    const cd_real *s[6], *g[6];
} cd__short;

CD_FN void cd__short_at(const cd__pass *x, const cd__run *q, int p, cd__short *h) {
    int k, e;
    for (k = 0; k < 6; ++k) {
        h->s[k] = x->src + (p & x->mask);
        h->g[k] = NULL;
    }
    for (e = 0; e < q->d; ++e) {
        k = e < q->last ? e : 3 + e - q->last;
        h->s[k] = x->src + ((p + x->off[q->e0 + e]) & x->mask);
        if (x->gc) h->g[k] = x->gc + (size_t)x->gof[q->e0 + e] + (size_t)(p - q->i0);
    }
    for (k = 0; k < 6; ++k)
        if (!h->g[k]) h->g[k] = h->g[3]; /* slot 3 is always a link of the particle */
}

/* The amounts of the CD__W particles p + t .. of a short-form run, whose
   concentrations are ci: uniform and per-link conductance. */
CD_FN cd__vec cd__short_u(const cd__short *h, int t, cd__vec ci, cd_real dtg) {
    cd__vec z = cd__vzero(), b, a;
    b = z + dtg * (cd__vload(h->s[0] + t) - ci);
    b += dtg * (cd__vload(h->s[1] + t) - ci);
    b += dtg * (cd__vload(h->s[2] + t) - ci);
    a = z + dtg * (cd__vload(h->s[3] + t) - ci);
    a += dtg * (cd__vload(h->s[4] + t) - ci);
    a += dtg * (cd__vload(h->s[5] + t) - ci);
    return b + a;
}
CD_FN cd__vec cd__short_g(const cd__short *h, int t, cd__vec ci, cd_real dt) {
    cd__vec z = cd__vzero(), b, a;
    b = z + dt * cd__vload(h->g[0] + t) * (cd__vload(h->s[0] + t) - ci);
    b += dt * cd__vload(h->g[1] + t) * (cd__vload(h->s[1] + t) - ci);
    b += dt * cd__vload(h->g[2] + t) * (cd__vload(h->s[2] + t) - ci);
    a = z + dt * cd__vload(h->g[3] + t) * (cd__vload(h->s[3] + t) - ci);
    a += dt * cd__vload(h->g[4] + t) * (cd__vload(h->s[4] + t) - ci);
    a += dt * cd__vload(h->g[5] + t) * (cd__vload(h->s[5] + t) - ci);
    return b + a;
}

/* out[t] = the amount of particle p + t, for the particles p .. end - 1 of
   run q: in the short form CD__W at a time. */
CD_FN void cd__amounts_piece(const cd__pass *x, const cd__run *q, int p, int end, cd_real *CD_RESTRICT out) {
    const cd_real *CD_RESTRICT src = x->src + (p & x->mask);
    int t = 0, len = end - p;
    if (q->short_form) {
        cd__short h;
        cd__short_at(x, q, p, &h);
        if (x->gc)
            for (; t + CD__W <= len; t += CD__W) cd__vstore(out + t, cd__short_g(&h, t, cd__vload(src + t), x->dt));
        else
            for (; t + CD__W <= len; t += CD__W) cd__vstore(out + t, cd__short_u(&h, t, cd__vload(src + t), x->dtg));
    }
    for (; t < len; ++t) out[t] = cd__gather(x, q, p + t);
}

/* The runs of block b, piece by piece: out[i] for its particles. */
CD_FN void cd__amounts_block(const cd__pass *x, int b, cd_real *out, cd__part *pt) {
    int i = b * CD__BLOCK, hi = cd__block_end(x->n, b), q = x->bmap[b];
    pt->status = CD_OK;
    while (i < hi) {
        const cd__run *r;
        int end;
        if (!cd__run_ok(x, q, i)) {
            pt->status = CD_ERR_INDEX_RANGE;
            return;
        }
        r = &x->runs[q];
        end = r->i0 + r->len < hi ? r->i0 + r->len : hi;
        cd__amounts_piece(x, r, i, end, out + i);
        if (end == r->i0 + r->len) ++q;
        i = end;
    }
}

/* diag[i] = the sum of particle i's conductances in link order, for block b. */
CD_FN void cd__diag_block(const cd__pass *x, cd_real g_all, int b, cd_real *diag, cd__part *pt) {
    int i = b * CD__BLOCK, hi = cd__block_end(x->n, b), q = x->bmap[b], e;
    pt->status = CD_OK;
    while (i < hi) {
        const cd__run *r;
        if (!cd__run_ok(x, q, i)) {
            pt->status = CD_ERR_INDEX_RANGE;
            return;
        }
        r = &x->runs[q];
        for (; i < hi && i - r->i0 < r->len; ++i) {
            cd_real sum = 0;
            for (e = 0; e < r->d; ++e)
                sum += x->gc ? x->gc[(size_t)x->gof[r->e0 + e] + (size_t)(i - r->i0)] : g_all;
            diag[i] = sum;
        }
        if (i - r->i0 >= r->len) ++q;
    }
}
/* ---- the explicit step ------------------------------------------------------------ */

/* What every step checks before it reads the arrays: the views, dt (finite,
   >= 0, within the real type), the stability limit. */
CD_FN int cd__step_guard(const cd_system *s, double dt) {
    int st = cd__check_views(s);
    if (st) return st;
    if (!(dt >= 0) || !(dt <= CD__REAL_MAX)) return CD_ERR_INVALID_ARGUMENT;
    if (!(s->dt_max > 0)) return CD_ERR_NOT_PREPARED;
    if (dt > s->dt_max) return CD_ERR_UNSTABLE;
    return CD_OK;
}

/* The link kernel on the link list (the steps use it when the block holds no
   rows for the present views): dn[i] += sum over links of the amount moved
   into i, q = dt g (c_i - c_j) per link (paper eq. 1). Consecutive links that
   share their first particle (as the packing builders list them) sum its
   amount in a register, then add it: the rows (cd__gather) reproduce exactly
   this order and grouping. Correct for links in any order. An index outside
   [0, n) stops it before it is used (CD_ERR_INDEX_RANGE; dn is scratch). */
CD_FN int cd__link_amounts(const cd_links *l, int n, const cd_real *CD_RESTRICT c,
                           cd_real *CD_RESTRICT dn, cd_real dt) {
    const int *CD_RESTRICT li = l->i;
    const int *CD_RESTRICT lj = l->j;
    const cd_real *CD_RESTRICT g = l->g;
    cd_real dtg = dt * l->g_all;
    unsigned un = (unsigned)n;
    int k = 0, nl = l->n;
    while (k < nl) {
        int a = li[k];
        cd_real ca, acc = 0;
        if ((unsigned)a >= un) return CD_ERR_INDEX_RANGE;
        ca = c[a];
        if (g) {
            do {
                int b = lj[k];
                cd_real q;
                if ((unsigned)b >= un) return CD_ERR_INDEX_RANGE;
                q = dt * g[k] * (ca - c[b]);
                acc -= q;
                dn[b] += q;
            } while (++k < nl && li[k] == a);
        } else {
            do {
                int b = lj[k];
                cd_real q;
                if ((unsigned)b >= un) return CD_ERR_INDEX_RANGE;
                q = dtg * (ca - c[b]);
                acc -= q;
                dn[b] += q;
            } while (++k < nl && li[k] == a);
        }
        dn[a] += acc;
    }
    return CD_OK;
}

/* The caller's particle arrays as restrict locals: a store to c[] cannot
   change role[] or measure[], so the loop keeps them in registers. w holds
   the amounts on entry; the pass leaves the old concentration of every free
   and exposed particle there, for the roll-back. */
typedef struct cd__apply_ctx {
    cd_real *CD_RESTRICT c;
    cd_real *CD_RESTRICT w;
    const unsigned char *CD_RESTRICT role;
    const cd_real *CD_RESTRICT measure;
    const cd_real *CD_RESTRICT inv;      /* the rows' 1 / measure, or NULL: from measure */
    const cd_real *CD_RESTRICT k_env;
    const cd_real *CD_RESTRICT c_env;
    cd_real measure_all, inv_all, dt;
    int own;                     /* the ghosts from here on are left as they are */
} cd__apply_ctx;

/* What the pass adds up besides the rounding: the release, and a fault of a
   role or of the environment arrays (the last one met). */
typedef struct cd__apply_sums {
    double released;
    int status;
} cd__apply_sums;

/* Applies the amount w[i] to particle i by its role. Returns, in float
   builds, the rounding gain m (c_new - c_old) - amount (in double, where it
   cannot overflow), in double builds c_new itself: either way the pass's sum
   of them is finite when every new concentration is, which makes it the
   step's finiteness test. */
CD_FN double cd__apply_one(const cd__apply_ctx *x, int i, cd__apply_sums *t) {
    int r = x->role ? (int)x->role[i] : (int)CD_FREE;
    cd_real dn = x->w[i], old = x->c[i];
    cd_real m = x->measure ? x->measure[i] : x->measure_all;
    cd_real inv = x->inv ? x->inv[i] : x->measure ? 1 / m : x->inv_all; /* uniform: a multiply, not a divide */
    if (i >= x->own) return CD__NARROW ? (double)(old - old) : (double)old; /* a ghost */
    if (r != CD_FREE) {
        cd_real out;
        if (r == CD_FIXED) {
            t->released += (double)dn;
            return CD__NARROW ? (double)(old - old) : (double)old; /* it must be finite too */
        }
        if (r != CD_EXPOSED || !x->k_env || !x->c_env) {
            t->status = r != CD_EXPOSED ? CD_ERR_BAD_ROLE : CD_ERR_NO_ENVIRONMENT;
            return 0;
        }
        out = x->dt * x->k_env[i] * (old - x->c_env[i]);
        t->released += (double)out;
        dn -= out;
    }
    x->w[i] = old;
    x->c[i] = old + dn * inv;
    return CD__NARROW ? (double)m * ((double)x->c[i] - (double)old) - (double)dn : (double)x->c[i];
}

/* Every concentration finite: the exact test where the sum of finite
   concentrations overflowed. */
CD_FN int cd__all_finite(const cd_real *c, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!cd__finite((double)c[i])) return 0;
    return 1;
}

/* Puts back the concentrations the pass changed (their old values are in w). */
CD_FN void cd__roll_back(cd_system *s, const cd_real *w) {
    int i;
    for (i = 0; i < cd__own(&s->p); ++i) {
        int r = cd__role(&s->p, i);
        if (r == CD_FREE || (r == CD_EXPOSED && s->p.k_env && s->p.c_env)) s->p.c[i] = w[i];
    }
}

/* What particle i released in the step just applied: the amount in w (fixed),
   or what left to the environment at the old concentration in w (exposed). */
CD_FN double cd__euler_each(const cd_system *s, const cd_real *w, int i, cd_real dt) {
    int r = cd__role(&s->p, i);
    if (r == CD_FIXED) return (double)w[i];
    if (r == CD_EXPOSED) return (double)(dt * s->p.k_env[i] * (w[i] - s->p.c_env[i]));
    return 0;
}

/* Adds each particle's release to released_each, or changes nothing and
   returns CD_ERR_NON_FINITE when a sum would not be finite. */
CD_FN int cd__euler_add_each(cd_system *s, const cd_real *w, cd_real dt) {
    double *each = s->p.released_each;
    int i, own = cd__own(&s->p);
    for (i = 0; i < own; ++i)
        if (!cd__finite(each[i] + cd__euler_each(s, w, i, dt))) return CD_ERR_NON_FINITE;
    for (i = 0; i < own; ++i)
        if (cd__role(&s->p, i) != CD_FREE) each[i] += cd__euler_each(s, w, i, dt);
    return CD_OK;
}

/* Applies the amounts w to the concentrations by role, in place, and adds
   the amount released (into fixed particles and to the environment) and the
   rounding gain to the budgets (1 / measure from inv when it is not NULL,
   the rows' copy, as the rows' step takes it). The gains sum per block of CD__BLOCK
   particles in four partial sums (the block's last n mod 4 into the first),
   then the blocks in order, as the rows' step does. When a result is not
   finite (or a role or an environment array is at fault) it puts the old
   concentrations back and changes nothing. */
CD_FN int cd__apply_amounts(cd_system *s, cd_real *w, cd_real dt, const cd_real *inv) {
    cd__apply_ctx x;
    cd__apply_sums t;
    double sum = 0, released, rounding = s->rounding;
    int b, n = s->p.n, st;
    x.c = s->p.c; x.w = w; x.role = s->p.role; x.measure = s->p.measure; x.inv = s->p.measure ? inv : NULL;
    x.k_env = s->p.k_env; x.c_env = s->p.c_env;
    x.measure_all = s->p.measure_all; x.inv_all = 1 / s->p.measure_all; x.dt = dt;
    x.own = cd__own(&s->p);
    t.released = 0; t.status = CD_OK;
    for (b = 0; b < cd__blocks(n); ++b) {
        double r0 = 0, r1 = 0, r2 = 0, r3 = 0;
        int i = b * CD__BLOCK, hi = cd__block_end(n, b);
        for (; i + 4 <= hi; i += 4) {
            r0 += cd__apply_one(&x, i, &t);
            r1 += cd__apply_one(&x, i + 1, &t);
            r2 += cd__apply_one(&x, i + 2, &t);
            r3 += cd__apply_one(&x, i + 3, &t);
        }
        for (; i < hi; ++i) r0 += cd__apply_one(&x, i, &t);
        sum += (r0 + r1) + (r2 + r3);
    }
    released = s->released + t.released;
    if (CD__NARROW) rounding += sum;
    st = t.status;
    if (st == CD_OK && (!cd__finite(released) || !cd__finite(rounding) ||
                        (!cd__finite(sum) && (CD__NARROW || !cd__all_finite(s->p.c, n)))))
        st = CD_ERR_NON_FINITE;
    if (st == CD_OK && s->p.released_each) st = cd__euler_add_each(s, w, dt);
    if (st) {
        cd__roll_back(s, w);
        return st;
    }
    s->released = released;
    s->rounding = rounding;
    return CD_OK;
}

/* ---- the explicit step on the rows ------------------------------------------------
   One pass, in place: each particle's amount from its row at the old
   concentrations, which w holds (copied CD__CHUNK particles at a time, band
   particles ahead of the ones updated), its update by role, the amount it
   released booked in order. The threads take contiguous ranges of blocks;
   each first copies the band particles at both ends of its range, which its
   neighbours read, and waits for the others (then no thread reads a
   concentration another one has changed). After the pass: the verdict in
   block order, then the budgets (or, on any fault, c back from w). */

typedef struct cd__euler {
    cd__pass x;                  /* src = w */
    cd_real *c, *w, *amounts;    /* amounts: the released amounts of a block's non-free particles, in order */
    const unsigned char *role;
    const cd_real *inv, *measure, *k_env, *c_env;
    const double *each;
    cd__part *parts;
    cd__vec inv_v;               /* 1 / measure_all in every lane */
    cd_real dt, inv_all, measure_all;
    double *rel;                 /* a deep pass (cd__deep): the released amounts summed here in
                                    index order, amounts unused; NULL: stored in amounts */
    int band, own;               /* own: the ghosts from here on are left as they are */
    int wmask, cmask;            /* particle i's old value is w[i & wmask], its new one c[i & cmask] */
} cd__euler;

/* Particle i's update by its role from its old concentration and the amount
   dn it receives, as cd__apply_one does; into its block's part (the block
   starts at lo; its particles from hi4 on are summed in the first of the
   four partial sums, as in cd__apply_amounts). */
CD_FN void cd__euler_one(const cd__euler *u, int i, int lo, int hi4, cd_real old, cd_real dn, cd__part *pt) {
    int r = u->role ? (int)u->role[i] : (int)CD_FREE;
    cd_real amount = 0;
    double v;
    if (i >= u->own) { /* a ghost: read by its neighbours, never updated, nothing booked */
        pt->sum[i < hi4 ? (i - lo) & 3 : 0] += CD__NARROW ? (double)(old - old) : (double)old;
        return;
    }
    if (r == CD_FIXED) {
        amount = dn;
        v = CD__NARROW ? (double)(old - old) : (double)old; /* it must be finite too */
    } else {
        cd_real cn;
        if (r == CD_EXPOSED && u->k_env && u->c_env) {
            amount = u->dt * u->k_env[i] * (old - u->c_env[i]);
            dn -= amount;
        } else if (r != CD_FREE) {
            pt->status = r != CD_EXPOSED ? CD_ERR_BAD_ROLE : CD_ERR_NO_ENVIRONMENT;
            return;
        }
        cn = old + dn * (u->inv ? u->inv[i] : u->inv_all);
        u->c[i & u->cmask] = cn;
        v = CD__NARROW ? (double)(u->measure ? u->measure[i] : u->measure_all) * ((double)cn - (double)old) - (double)dn
                       : (double)cn;
    }
    pt->sum[i < hi4 ? (i - lo) & 3 : 0] += v;
    if (r != CD_FREE) {
        if (u->rel) *u->rel += (double)amount;
        else u->amounts[lo + pt->count++] = amount;
    }
    if (u->each && !cd__finite(u->each[i] + (double)amount)) pt->bad_each = 1;
}

/* The roles of the CD__W particles from i: 1 all free, 2 all fixed, 0 mixed
   (up to eight roles in one integer compare). */
CD_FN int cd__roles_of(const unsigned char *role, int i) {
    unsigned long long v = 0, fixed = 0x0101010101010101ULL >> 8 * (8 - (CD__W < 8 ? CD__W : 8));
    int k, any = 0, all = 1;
    if (!role) return 1;
    if (CD__W <= 8) {
        memcpy(&v, role + i, (size_t)CD__W);
        return v == 0 ? 1 : v == fixed ? 2 : 0;
    }
    for (k = 0; k < CD__W; ++k) {
        any |= role[i + k];
        all &= role[i + k] == CD_FIXED;
    }
    return any == 0 ? 1 : all ? 2 : 0;
}

/* The CD__W particles from i with their old concentrations ci and amounts
   dn that the loop of cd__euler_chunk leaves: free ones in float builds
   (stored already: their rounding gains), fixed ones (in vectors in double
   builds), any other group (or with released_each) one by one. Returns
   what the group adds to the finiteness sum in vectors. */
CD__FN_COLD cd__vec cd__euler_group(const cd__euler *u, int i, int lo, int hi4, cd__vec ci, cd__vec dn,
                                    cd__part *pt) {
    cd_real cl[CD__W], dl[CD__W];
    int k, kind = u->each ? 0 : cd__roles_of(u->role, i);
    memcpy(cl, &ci, sizeof ci);
    memcpy(dl, &dn, sizeof dn);
    if (kind == 1) {
        for (k = 0; k < CD__W; ++k) {
            double m = (double)(u->measure ? u->measure[i + k] : u->measure_all);
            pt->sum[i + k < hi4 ? (i + k - lo) & 3 : 0] +=
                m * ((double)u->c[(i + k) & u->cmask] - (double)cl[k]) - (double)dl[k];
        }
    } else if (kind == 2 && !CD__NARROW) {
        if (u->rel)
            for (k = 0; k < CD__W; ++k) *u->rel += (double)dl[k];
        else {
            cd__vstore(u->amounts + lo + pt->count, dn);
            pt->count += CD__W;
        }
        return ci; /* it must be finite too */
    } else {
        for (k = 0; k < CD__W; ++k) cd__euler_one(u, i + k, lo, hi4, cl[k], dl[k], pt);
    }
    return cd__vzero();
}

/* The released_each entries of CD__W free particles are finite: what
   cd__euler_one checks of a free particle (it books nothing), so that a group
   of them can take the vector update (else one by one, which flags it). */
CD_FN int cd__each_finite(const double *each) {
    int k, ok = 1;
    for (k = 0; k < CD__W; ++k) ok &= cd__finite(each[k]);
    return ok;
}

/* The len roles from role are all CD_FREE (NULL: all are), eight at a time. */
CD_FN int cd__all_free(const unsigned char *role, int len) {
    uint64_t any = 0, v;
    int t = 0;
    if (!role) return 1;
    for (; t + 8 <= len; t += 8) {
        memcpy(&v, role + t, 8);
        any |= v;
    }
    for (; t < len; ++t) any |= role[t];
    return any == 0;
}

/* The fused loops of the short form (cd__euler_fused) with every pointer in a
   local: uniform (g_all and measure_all) and per link (g and measure). The
   sums are cd__short_u's and cd__short_g's with one +0 less: the two groups
   are added before the +0, not each after one (the same bits: a +0 only
   turns a -0 into +0, and no non-zero partial sum depends on the sign of a
   zero). Return how many particles they updated (a multiple of CD__W). */
CD_FN int cd__fused_u(const cd__short *h, const cd_real *CD_RESTRICT src, cd_real *CD_RESTRICT c, int len, cd_real dtg,
                      cd__vec inv, cd__vec *fin) {
    const cd_real *s0 = h->s[0], *s1 = h->s[1], *s2 = h->s[2], *s3 = h->s[3], *s4 = h->s[4], *s5 = h->s[5];
    cd__vec f = *fin, z = cd__vzero(), dv = z + dtg;
    int t;
    for (t = 0; t + CD__W <= len; t += CD__W) {
        cd__vec ci = cd__vload(src + t), b, a, cn;
        b = dv * (cd__vload(s0 + t) - ci);
        b += dv * (cd__vload(s1 + t) - ci);
        b += dv * (cd__vload(s2 + t) - ci);
        a = dv * (cd__vload(s3 + t) - ci);
        a += dv * (cd__vload(s4 + t) - ci);
        a += dv * (cd__vload(s5 + t) - ci);
        cn = ci + (z + (b + a)) * inv;
        cd__vstore(c + t, cn);
        f += cn;
    }
    *fin = f;
    return t;
}
CD_FN int cd__fused_g(const cd__short *h, const cd_real *CD_RESTRICT src, const cd_real *CD_RESTRICT inv,
                      cd_real *CD_RESTRICT c, int len, cd_real dt, cd__vec *fin) {
    const cd_real *s0 = h->s[0], *s1 = h->s[1], *s2 = h->s[2], *s3 = h->s[3], *s4 = h->s[4], *s5 = h->s[5];
    const cd_real *g0 = h->g[0], *g1 = h->g[1], *g2 = h->g[2], *g3 = h->g[3], *g4 = h->g[4], *g5 = h->g[5];
    cd__vec f = *fin, z = cd__vzero(), dv = z + dt;
    int t;
    for (t = 0; t + CD__W <= len; t += CD__W) {
        cd__vec ci = cd__vload(src + t), b, a, cn;
        b = dv * cd__vload(g0 + t) * (cd__vload(s0 + t) - ci);
        b += dv * cd__vload(g1 + t) * (cd__vload(s1 + t) - ci);
        b += dv * cd__vload(g2 + t) * (cd__vload(s2 + t) - ci);
        a = dv * cd__vload(g3 + t) * (cd__vload(s3 + t) - ci);
        a += dv * cd__vload(g4 + t) * (cd__vload(s4 + t) - ci);
        a += dv * cd__vload(g5 + t) * (cd__vload(s5 + t) - ci);
        cn = ci + (z + (b + a)) * cd__vload(inv + t);
        cd__vstore(c + t, cn);
        f += cn;
    }
    *fin = f;
    return t;
}

/* The free particles p .. end - 1 of run q, in double builds: each one's
   amount and update in one loop (the amounts of cd__amounts_piece, the
   update of cd__euler_chunk's vector loop, CD__W at a time in the short
   form, else cd__gather and cd__euler_one); returns the finiteness sum of
   the vectors. */
CD_FN cd__vec cd__euler_fused(const cd__euler *u, const cd__run *q, int p, int end, int lo, int hi4, cd__part *pt) {
    const cd__pass *x = &u->x;
    const cd_real *CD_RESTRICT src = x->src + (p & x->mask), *CD_RESTRICT inv = u->inv ? u->inv + p : NULL;
    cd_real *CD_RESTRICT c = u->c + (p & u->cmask);
    cd__vec fin = cd__vzero();
    int t = 0, len = end - p;
    if (q->short_form) {
        cd__short h;
        cd__short_at(x, q, p, &h);
        if (x->gc && inv) t = cd__fused_g(&h, src, inv, c, len, x->dt, &fin);
        else if (!x->gc && !inv) t = cd__fused_u(&h, src, c, len, x->dtg, u->inv_v, &fin);
        else
            for (; t + CD__W <= len; t += CD__W) {
                cd__vec ci = cd__vload(src + t);
                cd__vec d = x->gc ? cd__short_g(&h, t, ci, x->dt) : cd__short_u(&h, t, ci, x->dtg);
                cd__vec cn = ci + d * (inv ? cd__vload(inv + t) : u->inv_v);
                cd__vstore(c + t, cn);
                fin += cn;
            }
    }
    for (; t < len; ++t) cd__euler_one(u, p + t, lo, hi4, src[t], cd__gather(x, q, p + t), pt);
    return fin;
}

/* The chunk with any roles (or released_each, or ghosts): its amounts, then
   its updates. */
CD_FN cd__vec cd__euler_chunk_any(const cd__euler *u, int p, int pe, int lo, int hi4, int *q, cd__part *pt) {
    const cd__pass *x = &u->x;
    const cd_real *CD_RESTRICT w = u->w + (p & u->wmask), *CD_RESTRICT inv = u->inv ? u->inv + p : NULL;
    const unsigned char *role = u->role ? u->role + p : NULL;
    cd_real *CD_RESTRICT c = u->c + (p & u->cmask);
    cd_real dn[CD__CHUNK];
    cd__vec fin = cd__vzero();
    int i = p, t = 0, len = pe - p;
    while (i < pe) {
        const cd__run *r;
        int end;
        if (!cd__run_ok(x, *q, i)) {
            pt->status = CD_ERR_INDEX_RANGE;
            return fin;
        }
        r = &x->runs[*q];
        end = r->i0 + r->len < pe ? r->i0 + r->len : pe;
        cd__amounts_piece(x, r, i, end, dn + (i - p));
        if (end == r->i0 + r->len) ++*q;
        i = end;
    }
    for (; t + CD__W <= len && p + t + CD__W <= u->own; t += CD__W) { /* a group reaching a ghost: one by one */
        cd__vec ci = cd__vload(w + t), d = cd__vload(dn + t);
        int kind = role ? cd__roles_of(role, t) : 1;
        if (kind == 1 && (!u->each || cd__each_finite(u->each + p + t))) {
            cd__vec cn = ci + d * (inv ? cd__vload(inv + t) : u->inv_v);
            int k;
            cd__vstore(c + t, cn);
            if (!CD__NARROW) {
                fin += cn; /* only its finiteness matters */
                continue;
            }
            for (k = 0; !u->each && k < CD__W; ++k) { /* float: their rounding gains, as cd__euler_group */
                int pk = p + t + k;
                double m = (double)(u->measure ? u->measure[pk] : u->measure_all);
                pt->sum[pk < hi4 ? (pk - lo) & 3 : 0] += m * ((double)c[t + k] - (double)w[t + k]) - (double)dn[t + k];
            }
            if (!u->each) continue;
        } else if (kind == 2 && !CD__NARROW && !u->rel) { /* fixed: their amounts, as cd__euler_group books them */
            cd__vstore(u->amounts + lo + pt->count, d);
            pt->count += CD__W;
            fin += ci;
            continue;
        }
        fin += cd__euler_group(u, p + t, lo, hi4, ci, d, pt);
    }
    for (; t < len; ++t) cd__euler_one(u, p + t, lo, hi4, w[t], dn[t], pt);
    return fin;
}

/* The particles p .. pe - 1 (a chunk of block b, whose first particle is
   lo), from run *q on; all free (double builds): run by run, each piece's
   amounts and updates in one loop (cd__euler_fused); else their amounts,
   run by run, then their updates, the free ones CD__W at a time. A run that
   does not fit the rows stops the block's updates (CD_ERR_INDEX_RANGE).
   Returns the finiteness sum of the groups updated in vectors. */
CD_FN cd__vec cd__euler_chunk(const cd__euler *u, int p, int pe, int lo, int hi4, int *q, cd__part *pt) {
    const cd__pass *x = &u->x;
    cd__vec fin = cd__vzero();
    int i = p;
    if (CD__NARROW || u->each || pe > u->own || !cd__all_free(u->role ? u->role + p : NULL, pe - p))
        return cd__euler_chunk_any(u, p, pe, lo, hi4, q, pt);
    while (i < pe) {
        const cd__run *r;
        int end;
        if (!cd__run_ok(x, *q, i)) {
            pt->status = CD_ERR_INDEX_RANGE;
            return fin;
        }
        r = &x->runs[*q];
        end = r->i0 + r->len < pe ? r->i0 + r->len : pe;
        fin += cd__euler_fused(u, r, i, end, lo, hi4, pt);
        if (end == r->i0 + r->len) ++*q;
        i = end;
    }
    return fin;
}

/* Before the particles p .. pe - 1 of the range rlo .. rhi - 1 are updated:
   the old concentrations up to pe - 1 + band into w (those of the range's
   first and last band particles are there already, cd__euler_edges). */
CD_FN void cd__euler_ahead(const cd__euler *u, int p, int pe, int rlo, int rhi) {
    int band = u->band, from, to;
    if (band >= rhi - p || band >= rhi - rlo - band) return;
    from = p + band;
    to = band >= rhi - pe ? rhi : pe + band;
    if (to > rhi - band) to = rhi - band;
    if (from < to) memcpy(u->w + from, u->c + from, sizeof(cd_real) * (size_t)(to - from));
}
CD_FN void cd__euler_edges(const cd__euler *u, int rlo, int rhi) {
    size_t m = (size_t)(u->band < rhi - rlo ? u->band : rhi - rlo);
    memcpy(u->w + rlo, u->c + rlo, sizeof(cd_real) * m);
    memcpy(u->w + rhi - (int)m, u->c + rhi - (int)m, sizeof(cd_real) * m);
}

/* Block b of the range rlo .. rhi - 1, a chunk at a time (after a fault in
   the rows the copies go on, so that w holds every old concentration for
   the roll-back). */
CD_FN void cd__euler_block(const cd__euler *u, int b, int rlo, int rhi) {
    cd__part *pt = &u->parts[b];
    cd__vec fin = cd__vzero();
    cd_real lanes[CD__W];
    int lo = b * CD__BLOCK, hi = cd__block_end(u->x.n, b), hi4 = lo + ((hi - lo) & ~3), q = u->x.bmap[b], p, k;
    memset(pt, 0, sizeof *pt);
    for (p = lo; p < hi;) {
        int pe = hi - p > CD__CHUNK ? p + CD__CHUNK : hi;
        cd__euler_ahead(u, p, pe, rlo, rhi);
        if (pt->status != CD_ERR_INDEX_RANGE) fin += cd__euler_chunk(u, p, pe, lo, hi4, &q, pt);
        p = pe;
    }
    memcpy(lanes, &fin, sizeof fin);
    for (k = 0; k < CD__W; ++k) pt->sum[0] += (double)lanes[k];
}

/* The budgets from the blocks in order, then the new state, or the old one
   back on any fault. */
CD_FN int cd__euler_verdict(cd_system *s, const cd__euler *u) {
    double released = 0, rounding = 0;
    int b, k, nb = cd__blocks(s->p.n), st = CD_OK, bad = 0, bad_each = 0;
    for (b = 0; b < nb; ++b) {
        const cd__part *pt = &u->parts[b];
        int lo = b * CD__BLOCK;
        double sum = (pt->sum[0] + pt->sum[1]) + (pt->sum[2] + pt->sum[3]);
        if (pt->status) st = pt->status;
        for (k = 0; k < pt->count; ++k) released += (double)u->amounts[lo + k];
        rounding += sum;
        if (!cd__finite(sum) && (CD__NARROW || !cd__all_finite(u->c + lo, cd__block_end(s->p.n, b) - lo))) bad = 1;
        bad_each |= pt->bad_each;
    }
    released = s->released + released;
    rounding = CD__NARROW ? s->rounding + rounding : s->rounding;
    if (st == CD_OK && (!cd__finite(released) || !cd__finite(rounding) || bad || bad_each)) st = CD_ERR_NON_FINITE;
    if (st) {
        memcpy(u->c, u->w, sizeof(cd_real) * (size_t)s->p.n);
        return st;
    }
    if (s->p.released_each) {
        CD__OMP(omp parallel for schedule(static) if(nb > 1))
        for (b = 0; b < nb; ++b) {
            int i, j = 0, lo = b * CD__BLOCK, hi = cd__block_end(s->p.n, b);
            if (hi > u->own) hi = u->own;
            for (i = lo; i < hi; ++i)
                if (u->role && u->role[i] != CD_FREE) s->p.released_each[i] += (double)u->amounts[lo + j++];
        }
    }
    s->released = released;
    s->rounding = rounding;
    return CD_OK;
}

CD_FN int cd__euler_rows(cd_system *s, const cd__rows *r, cd_real dt) {
    cd__euler u;
    int nb = cd__blocks(s->p.n);
    cd__pass_init(&u.x, s, r, cd__reals(s, 0), dt);
    u.c = s->p.c; u.w = cd__reals(s, 0); u.amounts = cd__reals(s, 1);
    u.role = s->p.role; u.measure = s->p.measure; u.k_env = s->p.k_env; u.c_env = s->p.c_env;
    u.inv = s->p.measure ? (const cd_real *)(const void *)((const char *)s->work + r->inv) : NULL;
    u.each = s->p.released_each; u.parts = cd__parts(s);
    u.dt = dt; u.inv_all = 1 / s->p.measure_all; u.measure_all = s->p.measure_all;
    u.inv_v = cd__vzero() + u.inv_all;
    u.band = r->band;
    u.own = cd__own(&s->p);
    u.rel = NULL;
    u.wmask = u.cmask = -1;
    CD__OMP(omp parallel if(nb > 1))
    {
        int t = 0, nt = 1, b0, b1, rlo, rhi, b;
#if defined(_OPENMP)
        t = omp_get_thread_num();
        nt = omp_get_num_threads();
#endif
        b0 = (int)((double)nb * t / nt);
        b1 = (int)((double)nb * (t + 1) / nt);
        rlo = b0 * CD__BLOCK;
        rhi = b1 == nb ? s->p.n : b1 * CD__BLOCK;
        if (rlo < rhi) cd__euler_edges(&u, rlo, rhi);
        CD__OMP(omp barrier)
        for (b = b0; b < b1; ++b) cd__euler_block(&u, b, rlo, rhi);
    }
    return cd__euler_verdict(s, &u);
}

/* One explicit Euler step of size dt <= s->dt_max. */
CD_FN int cd_step_euler(cd_system *s, double dt) {
    const cd__rows *r;
    const cd_real *inv;
    cd_real *w;
    int st = cd__step_guard(s, dt);
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st || s->p.n == 0) return st;
    if ((r = cd__rows_of(s)) != NULL && cd__rows_kernel(r)) return cd__euler_rows(s, r, (cd_real)dt);
    w = cd__reals(s, 0);
    memset(w, 0, sizeof(cd_real) * (size_t)s->p.n);
    st = cd__link_amounts(&s->l, s->p.n, s->p.c, w, (cd_real)dt);
    if (st) return st;
    inv = r ? (const cd_real *)(const void *)((const char *)s->work + r->inv) : NULL; /* the rows' 1 / measure */
    return cd__apply_amounts(s, w, (cd_real)dt, inv);
}

/* ---- several explicit steps per pass (cd_advance) ------------------------------------
   cd_advance takes its Euler sub-steps up to CD_EULER_DEPTH at a time as one
   wavefront over the particles, CD__CHUNK at a time: while step 1 updates
   chunk u, step s updates chunk u - (s - 1) d, where d chunks cover the band
   (the largest |j - i| of the rows), so that each chunk's rows, roles,
   conductances and measures are read from memory once for the k steps and
   reused from the cache. Step 1 reads the old concentrations from w (copied
   ahead of it, as in one step); step s > 1 reads those of step s - 1 from a
   ring of M reals (a power of two >= (d + 1) CD__CHUNK + band: every value
   still to be read, whose next CD__CHUNK reals repeat its first ones so that
   a chunk reads any stretch contiguously); step k writes c in place. Every
   particle's amount and update are cd__euler_chunk's, each step's sums are
   formed per block in index order and its released amounts added in index
   order, so the k steps have the bits of k passes of one step. On one
   thread, without ghosts and released_each, and when the rings fit the
   second n reals of the Euler scratch; on any fault the old concentrations
   go back and cd_advance takes those sub-steps one at a time (which then
   report it as they do). */

/* What one step of a deep pass carries from chunk to chunk. */
typedef struct cd__level {
    cd__euler u;                 /* x.src = u.w: the step before's values; u.c: its own */
    cd__part pt;                 /* the present block's sums */
    cd__vec fin;                 /* and its vector part */
    double rel, rounding;        /* released (in index order) and the blocks' sums */
    int q, bad;                  /* the run of the next particle; a fault met */
} cd__level;

/* The depth (at most k) of a deep pass on the rows r, and its ring's size;
   0 when it cannot take one. */
CD_FN int cd__deep_plan(const cd_system *s, const cd__rows *r, int k, int *ring) {
    int ok = 1, d, m = CD__CHUNK;
    size_t avail, need;
    if (k > CD_EULER_DEPTH) k = CD_EULER_DEPTH;
    if (k < 2 || !r || s->p.n_ghost != 0 || s->p.released_each || s->p.n < 1 || r->band > INT_MAX / 8) return 0;
#if defined(_OPENMP)
    if (omp_get_max_threads() > 1) return 0;
#endif
    d = r->band / CD__CHUNK + 1;
    need = (size_t)(d + 1) * CD__CHUNK + (size_t)r->band;
    while ((size_t)m < need) m *= 2;
    avail = cd__reals_span(s, &ok) / sizeof(cd_real);
    if ((size_t)(k - 1) * (size_t)(m + CD__CHUNK) > avail) k = 1 + (int)(avail / (size_t)(m + CD__CHUNK));
    *ring = m;
    return k >= 2 ? k : 0;
}

/* Step L's chunk ch (cp: step 1's copy ahead into w; to_ring: its values go
   to a ring, the fixed particles' too), then, at the end of a block, the
   block's sums as cd__euler_block and cd__euler_verdict form them. */
CD_FN void cd__deep_chunk(cd__level *L, int ch, const cd__euler *cp, int to_ring) {
    cd__euler *u = &L->u;
    int n = u->x.n, p = ch * CD__CHUNK, pe = n - p > CD__CHUNK ? p + CD__CHUNK : n, b = p / CD__BLOCK;
    int lo = b * CD__BLOCK, hi = cd__block_end(n, b), hi4 = lo + ((hi - lo) & ~3), k;
    size_t len = sizeof(cd_real) * (size_t)(pe - p);
    if (p == lo) {
        memset(&L->pt, 0, sizeof L->pt);
        L->fin = cd__vzero();
        L->q = u->x.bmap[b];
    }
    if (cp) cd__euler_ahead(cp, p, pe, 0, n);
    if (to_ring) memcpy(u->c + (p & u->cmask), u->w + (p & u->wmask), len);
    if (L->pt.status != CD_ERR_INDEX_RANGE) L->fin += cd__euler_chunk(u, p, pe, lo, hi4, &L->q, &L->pt);
    if (to_ring && (p & u->cmask) == 0) memcpy(u->c + u->cmask + 1, u->c, len);
    if (pe == hi) {
        cd_real lanes[CD__W];
        double sum;
        memcpy(lanes, &L->fin, sizeof L->fin);
        for (k = 0; k < CD__W; ++k) L->pt.sum[0] += (double)lanes[k];
        sum = (L->pt.sum[0] + L->pt.sum[1]) + (L->pt.sum[2] + L->pt.sum[3]);
        if (L->pt.status || L->pt.bad_each || !cd__finite(sum)) L->bad = 1;
        L->rounding += sum;
    }
}

/* k Euler steps of dt in one pass (ring: cd__deep_plan's); CD_OK, or 1 with
   the state as it was. */
CD_FN int cd__deep(cd_system *s, const cd__rows *r, cd_real dt, int k, int ring) {
    cd__level lv[CD_EULER_DEPTH > 1 ? CD_EULER_DEPTH : 1];
    cd__euler cp;
    cd_real *w = cd__reals(s, 0), *rings = cd__reals(s, 1);
    int n = s->p.n, nch = n / CD__CHUNK + (n % CD__CHUNK != 0), d = r->band / CD__CHUNK + 1, t, j, bad = 0;
    double released = s->released, rounding = s->rounding;
    for (j = 0; j < k; ++j) {
        cd__euler *u = &lv[j].u;
        cd_real *src = j == 0 ? w : rings + (size_t)(j - 1) * (size_t)(ring + CD__CHUNK);
        cd__pass_init(&u->x, s, r, src, dt);
        u->x.mask = j == 0 ? -1 : ring - 1;
        u->w = src;
        u->c = j == k - 1 ? s->p.c : rings + (size_t)j * (size_t)(ring + CD__CHUNK);
        u->amounts = NULL;
        u->role = s->p.role; u->measure = s->p.measure; u->k_env = s->p.k_env; u->c_env = s->p.c_env;
        u->inv = s->p.measure ? (const cd_real *)(const void *)((const char *)s->work + r->inv) : NULL;
        u->each = NULL; u->parts = NULL;
        u->dt = dt; u->inv_all = 1 / s->p.measure_all; u->measure_all = s->p.measure_all;
        u->inv_v = cd__vzero() + u->inv_all;
        u->rel = &lv[j].rel;
        u->band = r->band;
        u->own = n;
        u->wmask = u->x.mask;
        u->cmask = j == k - 1 ? -1 : ring - 1;
        lv[j].rel = 0;
        lv[j].rounding = 0;
        lv[j].bad = 0;
    }
    cp = lv[0].u;
    cp.c = s->p.c;
    cd__euler_edges(&cp, 0, n);
    for (t = 0; t < nch + (k - 1) * d; ++t)
        for (j = 0; j < k; ++j)
            if (t - j * d >= 0 && t - j * d < nch) cd__deep_chunk(&lv[j], t - j * d, j == 0 ? &cp : NULL, j < k - 1);
    for (j = 0; j < k && !bad; ++j) { /* each step's verdict, in order */
        bad = lv[j].bad;
        released = released + lv[j].rel;
        if (CD__NARROW) rounding = rounding + lv[j].rounding;
        if (!cd__finite(released) || !cd__finite(rounding)) bad = 1;
    }
    if (bad) {
        memcpy(s->p.c, w, sizeof(cd_real) * (size_t)n);
        return 1;
    }
    s->released = released;
    s->rounding = rounding;
    return CD_OK;
}

/* ---- the rate operator, shared by the multi-stage and implicit methods ------------ */

/* A loop over the particles whose iterations are independent: split among
   the threads (results do not depend on the split), serial for one block. */
#define CD__OMP_FOR(n) CD__OMP(omp parallel for schedule(static) if((n) > CD__BLOCK))

CD_FN void cd__copy(cd_real *dst, const cd_real *src, int n) {
    int b, nb = cd__blocks(n);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        int lo = b * CD__BLOCK;
        memcpy(dst + lo, src + lo, sizeof(cd_real) * (size_t)(cd__block_end(n, b) - lo));
    }
}
CD_FN void cd__zero(cd_real *dst, int n) {
    int b, nb = cd__blocks(n);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        int lo = b * CD__BLOCK;
        memset(dst + lo, 0, sizeof(cd_real) * (size_t)(cd__block_end(n, b) - lo));
    }
}

/* out[i] = the amount particle i receives per unit time at the state y, the
   sum over its links of g (y_j - y_i): from the rows when the block holds
   them for the present views and they are not short (cd__rows_kernel; the
   blocks in parallel), else from the link list. */
CD_FN int cd__amounts(const cd_system *s, const cd_real *y, cd_real *out) {
    const cd__rows *r = cd__rows_of(s);
    cd__part *pt = cd__parts(s);
    cd__pass x;
    int b, nb = cd__blocks(s->p.n), st = CD_OK;
    if (!cd__rows_kernel(r)) {
        cd__zero(out, s->p.n);
        return cd__link_amounts(&s->l, s->p.n, y, out, 1);
    }
    cd__pass_init(&x, s, r, y, 1);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) cd__amounts_block(&x, b, out, &pt[b]);
    for (b = 0; b < nb; ++b)
        if (pt[b].status) st = pt[b].status;
    return st;
}

/* diag[i] = the sum of particle i's conductances, in link order. */
CD_FN int cd__diag(const cd_system *s, cd_real *diag) {
    const cd__rows *r = cd__rows_of(s);
    cd__part *pt = cd__parts(s);
    cd__pass x;
    int b, k, n = s->p.n, nb = cd__blocks(n), st = CD_OK;
    if (!r) {
        cd__zero(diag, n);
        for (k = 0; k < s->l.n; ++k) {
            int a = s->l.i[k], c = s->l.j[k];
            cd_real g = s->l.g ? s->l.g[k] : s->l.g_all;
            if ((unsigned)a >= (unsigned)n || (unsigned)c >= (unsigned)n) return CD_ERR_INDEX_RANGE;
            diag[a] += g;
            diag[c] += g;
        }
        return CD_OK;
    }
    cd__pass_init(&x, s, r, NULL, 1);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) cd__diag_block(&x, s->l.g_all, b, diag, &pt[b]);
    for (b = 0; b < nb; ++b)
        if (pt[b].status) st = pt[b].status;
    return st;
}

/* Roles valid, and the environment arrays present where a particle is
   exposed: what the rate operator indexes (one pass over the roles, which the
   multi-stage and implicit methods pay once per step). The first fault. */
CD_FN int cd__check_roles(const cd_system *s) {
    const cd_particles *p = &s->p;
    cd__part *pt;
    int b, nb = cd__blocks(p->n), st = CD_OK;
    if (!p->role) return CD_OK;
    pt = cd__parts(s);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        int i, hi = cd__block_end(p->n, b);
        pt[b].status = CD_OK;
        for (i = b * CD__BLOCK; i < hi && pt[b].status == CD_OK; ++i) {
            if (p->role[i] > CD_EXPOSED) pt[b].status = CD_ERR_BAD_ROLE;
            else if (p->role[i] == CD_EXPOSED && (!p->k_env || !p->c_env)) pt[b].status = CD_ERR_NO_ENVIRONMENT;
        }
    }
    for (b = 0; b < nb && st == CD_OK; ++b) st = pt[b].status;
    return st;
}

/* What the multi-stage and implicit steps check before they start. */
CD_FN int cd__heavy_guard(const cd_system *s, double dt, cd_method method) {
    int st = cd__step_guard(s, dt);
    if (st == CD_ERR_UNSTABLE) st = CD_OK; /* their own limits are checked where they apply */
    if (st == CD_OK) st = cd__check_settings(s, method != CD_RKL2);
    if (st == CD_OK) st = cd__work_status(s, method);
    if (st == CD_OK) st = cd__check_roles(s);
    return st;
}

/* Amount held by the owned non-fixed particles at the state y: sum of m_i y_i, in double. */
CD_FN double cd__held(const cd_particles *p, const cd_real *y) {
    double held = 0;
    int i;
    for (i = 0; i < cd__own(p); ++i)
        if (cd__role(p, i) != CD_FIXED) held += (double)cd__measure(p, i) * (double)y[i];
    return held;
}

/* rate[i] = dc_i/dt at the state y (0 for fixed particles); if each is not
   NULL, adds scale times what each particle passes out of the sample per unit
   time at y (into it if fixed, to the environment if exposed) to each[i]. */
CD_FN int cd__rate(const cd_system *s, const cd_real *y, cd_real *rate, cd_real *each, double scale) {
    const cd_particles *p = &s->p;
    int i, st = cd__amounts(s, y, rate);
    if (st) return st;
    CD__OMP_FOR(p->n)
    for (i = 0; i < p->n; ++i) {
        cd_real k = cd__k_env(p, i), env = k > 0 ? k * (p->c_env[i] - y[i]) : 0;
        if (i >= cd__own(p)) { /* a ghost: its owner moves it and books its release */
            rate[i] = 0;
            continue;
        }
        if (cd__fixed(p, i)) {
            if (each) each[i] += (cd_real)(scale * (double)rate[i]);
            rate[i] = 0;
            continue;
        }
        if (each) each[i] -= (cd_real)(scale * (double)env);
        rate[i] = (rate[i] + env) / cd__measure(p, i);
    }
    return CD_OK;
}

/* ---- RKL2: Runge-Kutta-Legendre super-time-stepping ---------------------------------
   Meyer, Balsara and Aslam, J. Comput. Phys. 257 (2014) 594, eqs. (16)-(18):
   s stages of the rate operator take one step of size dt, stable for
   dt <= dt_max (s^2 + s - 2)/4 (dt_max bounds the forward-Euler limit from
   below), second order in dt. Each particle's release follows the same
   linear recurrence as the stages; the step books the fall of the amount
   held, sum m_i (c_i - y_i) (per block, then the blocks in order), which
   stays exact to round-off however many stages (the recurrence of the total
   would gather their rounding). Fixed particles keep their concentration in
   every stage. */

/* The fewest stages (>= 2) that make a step of dt stable; -1 when dt is
   negative or not finite, dt_max not positive, or more than 2e9 stages would
   be needed. */
CD_FN int cd_rkl2_stages(double dt, double dt_max) {
    double need;
    int st;
    if (!(dt >= 0) || !(dt_max > 0)) return -1;
    need = 4 * dt / dt_max; /* s^2 + s - 2 >= need */
    if (!(need <= 4.0e18)) return -1;
    st = (int)ceil((-1 + sqrt(9 + 4 * need)) / 2);
    while ((double)st * st + st - 2 < need) ++st;
    return st < 2 ? 2 : st;
}

CD_FN double cd__rkl2_b(int j) { return j < 2 ? 1.0 / 3 : (j * (double)j + j - 2) / (2.0 * j * (j + 1)); }

/* The stage arrays: y0 the start, y1 and y2 the last two stages, r0 and r the
   rates at y0 and y1; e0, e1, e2 each particle's release at y0 and its
   recurrence (NULL when released_each is not kept). */
typedef struct cd__rkl2 {
    cd_real *y0, *y1, *y2, *r0, *r, *e0, *e1, *e2;
} cd__rkl2;

/* The stages of one step of dt; on return y1 is the new state and e1 (if
   kept) each particle's release. */
CD_FN int cd__rkl2_run(const cd_system *s, double dt, int stages, cd__rkl2 *k) {
    const cd_particles *p = &s->p;
    double w1 = 4.0 / ((double)stages * stages + stages - 2);
    int n = p->n, i, j, st;
    if (k->e0) cd__zero(k->e0, n);
    cd__copy(k->y0, p->c, n);
    if ((st = cd__rate(s, k->y0, k->r0, k->e0, 1)) != CD_OK) return st;
    /* stage 1: y1 = y0 + mu~_1 dt M(y0) */
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) k->y1[i] = k->y0[i] + (cd_real)(cd__rkl2_b(1) * w1 * dt) * k->r0[i];
    if (k->e0) {
        CD__OMP_FOR(n)
        for (i = 0; i < n; ++i) {
            k->e1[i] = (cd_real)(cd__rkl2_b(1) * w1 * dt * (double)k->e0[i]);
            k->e2[i] = 0;
        }
    }
    cd__copy(k->y2, k->y0, n); /* y_{j-2} for j = 2 */
    for (j = 2; j <= stages; ++j) {
        double b = cd__rkl2_b(j), b1 = cd__rkl2_b(j - 1), b2 = cd__rkl2_b(j - 2);
        double mu = (2.0 * j - 1) / j * b / b1, nu = -(j - 1.0) / j * b / b2;
        double mut = mu * w1, gat = -(1 - b1) * mut;
        cd_real *yj = k->y2; /* overwrites y_{j-2} */
        if (k->e0) {
            cd_real *t = k->e2; /* e_j = mu e_{j-1} + nu e_{j-2} + gat dt e_0 + mut dt e(y_{j-1}) */
            CD__OMP_FOR(n)
            for (i = 0; i < n; ++i)
                k->e2[i] = (cd_real)(mu * (double)k->e1[i] + nu * (double)k->e2[i] + gat * dt * (double)k->e0[i]);
            k->e2 = k->e1;
            k->e1 = t;
        }
        if ((st = cd__halo(s, k->y1)) != CD_OK) return st; /* the ghosts' stage j - 1 */
        if ((st = cd__rate(s, k->y1, k->r, k->e1, mut * dt)) != CD_OK) return st;
        CD__OMP_FOR(n)
        for (i = 0; i < n; ++i)
            yj[i] = !cd__moves(p, i) ? k->y0[i]
                    : (cd_real)(mu * (double)k->y1[i] + nu * (double)k->y2[i] + (1 - mu - nu) * (double)k->y0[i] +
                                mut * dt * (double)k->r[i] + gat * dt * (double)k->r0[i]);
        k->y2 = k->y1;
        k->y1 = yj; /* now y1 = y_j, y2 = y_{j-1} */
    }
    return CD_OK;
}

/* Writes the new state and the budgets, or nothing when one of them would
   not be finite. The stages are stored in cd_real, so the fall of the amount
   held takes up their rounding too (s->rounding is left as it is). */
CD_FN int cd__rkl2_commit(cd_system *s, const cd__rkl2 *k) {
    const cd_particles *p = &s->p;
    cd__part *pt = cd__parts(s);
    double released, bad = 0;
    int i, b, n = cd__own(p), nb = cd__blocks(n), st;
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        double out = 0;
        int j, hi = cd__block_end(n, b), bd = 0;
        for (j = b * CD__BLOCK; j < hi; ++j) {
            if (!cd__finite((double)k->y1[j])) bd = 1;
            if (k->e1 && !cd__finite(p->released_each[j] + (double)k->e1[j])) bd = 1;
            if (!cd__fixed(p, j)) out += (double)cd__measure(p, j) * ((double)p->c[j] - (double)k->y1[j]);
        }
        pt[b].sum[0] = out;
        pt[b].bad = bd;
    }
    for (b = 0; b < nb; ++b)
        if (pt[b].bad) bad = 1;
    released = s->released + cd__sum_parts(pt, nb, 0);
    if (!cd__finite(released)) bad = 1;
    if ((st = cd__reduce(s, &bad, 1, CD_REDUCE_MAX)) != CD_OK) return st; /* every rank commits, or none */
    if (bad > 0) return CD_ERR_NON_FINITE;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) {
        if (!cd__fixed(p, i)) p->c[i] = k->y1[i];
        if (k->e1) p->released_each[i] += (double)k->e1[i];
    }
    s->released = released;
    return CD_OK;
}

/* One RKL2 step of any dt (the stages cd_rkl2_stages(dt, s->dt_max), at most
   s->max_substeps: else CD_ERR_TOO_MUCH_WORK). A step of 0 is Euler's. */
CD_FN int cd_step_rkl2(cd_system *s, double dt) {
    cd__rkl2 k;
    double count = 0;
    int st = cd__heavy_guard(s, dt, CD_RKL2), stages = 0;
    if (st == CD_OK && dt != 0 && s->p.n != 0) {
        stages = cd_rkl2_stages(dt, s->dt_max);
        if (stages < 0 || stages > s->max_substeps) st = CD_ERR_TOO_MUCH_WORK;
        count = stages;
    }
    /* every rank the same status and stage count (the most any rank needs) */
    if ((st = cd__agree(s, st, &count)) != CD_OK || s->p.n == 0) return st;
    if (dt == 0) return cd_step_euler(s, 0); /* see cd__step_theta */
    stages = (int)count;
    k.y0 = cd__reals(s, 0); k.y1 = cd__reals(s, 1); k.y2 = cd__reals(s, 2);
    k.r0 = cd__reals(s, 3); k.r = cd__reals(s, 4);
    k.e0 = k.e1 = k.e2 = NULL;
    if (s->p.released_each) { k.e0 = cd__reals(s, 5); k.e1 = cd__reals(s, 6); k.e2 = cd__reals(s, 7); }
    if ((st = cd__rkl2_run(s, dt, stages, &k)) != CD_OK) return st;
    if ((st = cd__rkl2_commit(s, &k)) != CD_OK) return st;
    s->last_iterations = stages;
    return CD_OK;
}

/* ---- implicit theta steps: backward Euler (theta = 1), Crank-Nicolson (1/2) -----------
   M (x - c) = dt [theta Q(x) + (1 - theta) Q(c)] for the non-fixed particles
   (Q the amount rate, fixed particles as Dirichlet values), i.e. the
   symmetric positive definite system (M + theta dt L) x = rhs, solved by
   conjugate gradients with a Jacobi preconditioner, matrix-free on the link
   rows. The system is solved in scaled units (concentrations divided by their
   largest magnitude C, rows by the largest diagonal S) so that CG's dot
   products neither overflow nor underflow for concentrations up to 1e300 or
   measures from 1e-200 to 1e200. Summed over the non-fixed particles the
   equations say that the amount held falls by what crossed the boundary, so
   the step books sum m_i (c_i - x_i) as released: exact to round-off at any
   dt, where dt (theta f(x) + (1 - theta) f(c)) would cancel (the fluxes in
   and out of a sample near its steady state are large, their difference is
   not). The dot products and sums go per block of CD__BLOCK particles, then
   the blocks in order. Work: x, r, z, d, q, diag (6 n reals). Nothing is
   written to the caller's arrays unless CG converges and every result is
   finite. */

/* The theta step's arrays and scales. */
typedef struct cd__theta {
    cd_real *x, *r, *z, *d, *q, *diag;
    double dt, theta, tdt, inv_c, inv_s;
} cd__theta;

/* out = (M + theta dt L) v / S for the non-fixed entries of v (the fixed
   entries of v must be 0; out is 0 there). */
CD_FN int cd__apply_implicit(const cd_system *s, const cd__theta *t, const cd_real *v, cd_real *out) {
    const cd_particles *p = &s->p;
    int i, st;
    if ((st = cd__amounts(s, v, out)) != CD_OK) return st; /* out = sum_j g (v_j - v_i) */
    CD__OMP_FOR(p->n)
    for (i = 0; i < p->n; ++i)
        out[i] = !cd__moves(p, i) ? 0
                 : (cd_real)(t->inv_s * ((double)(cd__measure(p, i) * v[i]) +
                                         t->tdt * (double)(cd__k_env(p, i) * v[i] - out[i])));
    return CD_OK;
}

/* sum of a_i b_i over the owned particles in double: per block four partial
   sums over i mod 4 (the block's last n mod 4 into the first), then the
   blocks in order (the ranks' parts: cd__dots). */
CD_FN double cd__dot(const cd_system *s, const cd_real *a, const cd_real *b) {
    cd__part *pt = cd__parts(s);
    int k, n = cd__own(&s->p), nb = cd__blocks(n);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (k = 0; k < nb; ++k) {
        double d0 = 0, d1 = 0, d2 = 0, d3 = 0;
        int i = k * CD__BLOCK, hi = cd__block_end(n, k);
        for (; i + 4 <= hi; i += 4) {
            d0 += (double)a[i] * (double)b[i];
            d1 += (double)a[i + 1] * (double)b[i + 1];
            d2 += (double)a[i + 2] * (double)b[i + 2];
            d3 += (double)a[i + 3] * (double)b[i + 3];
        }
        for (; i < hi; ++i) d0 += (double)a[i] * (double)b[i];
        pt[k].sum[0] = (d0 + d1) + (d2 + d3);
    }
    return cd__sum_parts(pt, nb, 0);
}
/* v[0] = a . b and v[1] = e . f (when e is not NULL) over all the ranks: one reduction. */
CD_FN int cd__dots(const cd_system *s, const cd_real *a, const cd_real *b, const cd_real *e, const cd_real *f,
                   double *v) {
    v[0] = cd__dot(s, a, b);
    if (e) v[1] = cd__dot(s, e, f);
    return cd__reduce(s, v, e ? 2 : 1, CD_REDUCE_SUM);
}

/* The scales C (largest concentration, of the particles and of the exposed
   ones' environment) and S (largest diagonal), and diag = the scaled Jacobi
   preconditioner (1 for fixed particles and ghosts), all over the ranks.
   CD_ERR_NON_FINITE for a NaN or infinite input (on every rank). */
CD_FN int cd__theta_scales(const cd_system *s, cd__theta *t) {
    const cd_particles *p = &s->p;
    cd__part *pt;
    double cmax = 0, smax = 0, v[3];
    int i, b, nb = cd__blocks(p->n), st, bad = 0, own = cd__own(p);
    if ((st = cd__diag(s, t->diag)) != CD_OK) return st;
    pt = cd__parts(s);
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        double cm = 0, sm = 0;
        int j, hi = cd__block_end(p->n, b), bd = 0;
        for (j = b * CD__BLOCK; j < hi; ++j) {
            cd_real k_env = cd__k_env(p, j);
            double c = fabs((double)p->c[j]), e = k_env > 0 ? fabs((double)p->c_env[j]) : 0;
            if (j >= own) { /* a ghost: an owner's entry, scaled by the owner */
                t->diag[j] = 0;
                continue;
            }
            if (!cd__finite(c) || !cd__finite(e)) bd = 1;
            if (c > cm) cm = c;
            if (e > cm) cm = e;
            t->diag[j] = cd__fixed(p, j) ? 0
                         : (cd_real)((double)cd__measure(p, j) + t->tdt * (double)(t->diag[j] + k_env));
            if ((double)t->diag[j] > sm) sm = (double)t->diag[j];
        }
        pt[b].sum[0] = cm;
        pt[b].sum[1] = sm;
        pt[b].bad = bd;
    }
    for (b = 0; b < nb; ++b) {
        bad |= pt[b].bad;
        if (pt[b].sum[0] > cmax) cmax = pt[b].sum[0];
        if (pt[b].sum[1] > smax) smax = pt[b].sum[1];
    }
    v[0] = cmax; v[1] = smax; v[2] = bad || !cd__finite(cmax) || !cd__finite(smax);
    if ((st = cd__reduce(s, v, 3, CD_REDUCE_MAX)) != CD_OK) return st;
    if (v[2] > 0) return CD_ERR_NON_FINITE;
    cmax = v[0]; smax = v[1];
    t->inv_c = cmax > 0 ? 1 / cmax : 1;
    t->inv_s = smax > 0 ? 1 / smax : 1;
    CD__OMP_FOR(p->n)
    for (i = 0; i < p->n; ++i) t->diag[i] = !cd__moves(p, i) ? 1 : (cd_real)((double)t->diag[i] * t->inv_s);
    return CD_OK;
}

/* x = the scaled old state with its fixed entries 0 (CG's start), r = the
   scaled right-hand side (M x + (1 - theta) dt Q(x) + theta dt b) / S, b the
   Dirichlet and environment part of Q: the link amounts from the fixed
   values alone. q, z scratch. */
CD_FN int cd__theta_rhs(const cd_system *s, const cd__theta *t) {
    const cd_particles *p = &s->p;
    int i, n = p->n, st;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) t->x[i] = (cd_real)((double)p->c[i] * t->inv_c);
    if ((st = cd__amounts(s, t->x, t->q)) != CD_OK) return st;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) t->z[i] = cd__fixed(p, i) ? t->x[i] : 0;
    if ((st = cd__amounts(s, t->z, t->r)) != CD_OK) return st;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) {
        cd_real m = cd__measure(p, i), k_env = cd__k_env(p, i);
        double env_c = k_env > 0 ? t->inv_c * (double)p->c_env[i] : 0, x = (double)t->x[i];
        double qi = (double)t->q[i] + (double)k_env * (env_c - x), bi = (double)t->r[i] + (double)k_env * env_c;
        t->r[i] = !cd__moves(p, i) ? 0
                  : (cd_real)(t->inv_s * ((double)(m * t->x[i]) + (1 - t->theta) * t->dt * qi + t->tdt * bi));
    }
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i)
        if (cd__fixed(p, i)) t->x[i] = 0;
    return CD_OK;
}

/* Conjugate gradients with the Jacobi preconditioner diag on (M + theta dt L)
   x = r / S in scaled units: x the start and on return the solution, r the
   right-hand side and then the residual, z, d, q scratch; the fixed entries
   of every vector stay 0. Stops at a residual of cg_tol times the right-hand
   side's, or CD_ERR_NO_CONVERGENCE after cg_max_iter iterations (also for a
   NaN residual). s->last_iterations: the iterations taken. Distributed:
   the dot products over all the ranks, the ghost entries of x and d from
   their owners before each product with the matrix (the ghosts of x then
   follow their owners' updates exactly: the same alpha and d), so every
   rank iterates in step. */
CD_FN int cd__cg(cd_system *s, const cd__theta *t) {
    cd_real *x = t->x, *r = t->r, *z = t->z, *d = t->d, *q = t->q;
    const cd_real *diag = t->diag;
    double rz, bnorm, rnorm, v[2];
    int i, it, n = s->p.n, st;
    if ((st = cd__dots(s, r, r, NULL, NULL, v)) != CD_OK) return st;
    bnorm = sqrt(v[0]);
    if ((st = cd__halo(s, x)) != CD_OK) return st;
    if ((st = cd__apply_implicit(s, t, x, q)) != CD_OK) return st;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i) {
        r[i] -= q[i];
        z[i] = r[i] / diag[i];
        d[i] = z[i];
    }
    if ((st = cd__dots(s, r, z, r, r, v)) != CD_OK) return st;
    rz = v[0];
    rnorm = sqrt(v[1]);
    for (it = 0; it < s->cg_max_iter && rnorm > s->cg_tol * bnorm; ++it) {
        double alpha, rz_new;
        if ((st = cd__halo(s, d)) != CD_OK) return st;
        if ((st = cd__apply_implicit(s, t, d, q)) != CD_OK) return st;
        if ((st = cd__dots(s, d, q, NULL, NULL, v)) != CD_OK) return st;
        alpha = rz / v[0];
        CD__OMP_FOR(n)
        for (i = 0; i < n; ++i) {
            x[i] += (cd_real)(alpha * (double)d[i]);
            r[i] -= (cd_real)(alpha * (double)q[i]);
            z[i] = r[i] / diag[i];
        }
        if ((st = cd__dots(s, r, z, r, r, v)) != CD_OK) return st;
        rz_new = v[0];
        CD__OMP_FOR(n)
        for (i = 0; i < n; ++i) d[i] = (cd_real)((double)z[i] + rz_new / rz * (double)d[i]);
        rz = rz_new;
        rnorm = sqrt(v[1]);
    }
    s->last_iterations = it;
    return rnorm <= s->cg_tol * bnorm ? CD_OK : CD_ERR_NO_CONVERGENCE;
}

/* What particle i released over the step, dt (theta f_i(x) + (1 - theta)
   f_i(c)) in real units: x the new scaled state with its link amounts q, z
   the old scaled state with its link amounts r. */
CD_FN double cd__theta_each(const cd_system *s, const cd__theta *t, int i) {
    const cd_particles *p = &s->p;
    double k = (double)cd__k_env(p, i), f1, f0;
    if (cd__fixed(p, i)) {
        f1 = (double)t->q[i];
        f0 = (double)t->r[i];
    } else if (k > 0) {
        double e = t->inv_c * (double)p->c_env[i];
        f1 = k * ((double)t->x[i] - e);
        f0 = k * ((double)t->z[i] - e);
    } else {
        return 0;
    }
    return t->dt * (t->theta * f1 + (1 - t->theta) * f0) / t->inv_c;
}

/* After CG: the new state in real units into d (non-fixed entries), what the
   step released (the fall of the amount held) and, in float builds, what
   rounding to cd_real created. CD_ERR_NON_FINITE when a value would not be
   finite in cd_real. */
CD_FN int cd__theta_unscale(const cd_system *s, const cd__theta *t, double *out, double *gain) {
    const cd_particles *p = &s->p;
    cd__part *pt = cd__parts(s);
    int b, nb = cd__blocks(cd__own(p)), bad = 0;
    CD__OMP(omp parallel for schedule(static) if(nb > 1))
    for (b = 0; b < nb; ++b) {
        double o = 0, g = 0;
        int i, hi = cd__block_end(cd__own(p), b), bd = 0;
        for (i = b * CD__BLOCK; i < hi; ++i) {
            double xn, m;
            if (cd__fixed(p, i)) continue;
            xn = (double)t->x[i] / t->inv_c;
            if (!(fabs(xn) <= CD__REAL_MAX)) {
                bd = 1;
                continue;
            }
            m = (double)cd__measure(p, i);
            t->d[i] = (cd_real)xn;
            o += m * ((double)p->c[i] - xn);
            if (CD__NARROW) g += m * ((double)t->d[i] - xn);
        }
        pt[b].sum[0] = o;
        pt[b].sum[1] = g;
        pt[b].bad = bd;
    }
    for (b = 0; b < nb; ++b) bad |= pt[b].bad;
    *out = cd__sum_parts(pt, nb, 0);
    *gain = cd__sum_parts(pt, nb, 1);
    return !bad && cd__finite(*out) && cd__finite(*gain) ? CD_OK : CD_ERR_NON_FINITE;
}

/* Writes the new state, released_each and the budgets, or nothing when one
   of them would not be finite (on any rank: every rank commits, or none).
   The ghosts of x hold their owners' new entries (cd__cg). */
CD_FN int cd__theta_commit(cd_system *s, const cd__theta *t) {
    cd_particles *p = &s->p;
    double out = 0, gain = 0, released, rounding, fault;
    int i, n = p->n, own = cd__own(p), st, bad = 0;
    CD__OMP_FOR(n)
    for (i = 0; i < n; ++i)
        if (cd__fixed(p, i)) t->x[i] = (cd_real)((double)p->c[i] * t->inv_c);
    st = cd__theta_unscale(s, t, &out, &gain);
    released = s->released + out;
    rounding = s->rounding + gain;
    if (st == CD_OK && (!cd__finite(released) || !cd__finite(rounding))) st = CD_ERR_NON_FINITE;
    if (st == CD_OK && p->released_each) { /* link amounts at the new (q) and the old (z, r) scaled state */
        st = cd__amounts(s, t->x, t->q);
        CD__OMP_FOR(n)
        for (i = 0; i < n; ++i) t->z[i] = (cd_real)((double)p->c[i] * t->inv_c);
        if (st == CD_OK) st = cd__amounts(s, t->z, t->r);
        if (st == CD_OK) {
            CD__OMP(omp parallel for schedule(static) reduction(|:bad) if(own > CD__BLOCK))
            for (i = 0; i < own; ++i) bad |= !cd__finite(p->released_each[i] + cd__theta_each(s, t, i));
            if (bad) st = CD_ERR_NON_FINITE;
        }
    }
    fault = st != CD_OK;
    if ((i = cd__reduce(s, &fault, 1, CD_REDUCE_MAX)) != CD_OK) return i;
    if (st) return st;
    if (fault > 0) return CD_ERR_NON_FINITE;
    if (p->released_each) {
        CD__OMP_FOR(own)
        for (i = 0; i < own; ++i) p->released_each[i] += cd__theta_each(s, t, i);
    }
    CD__OMP_FOR(own)
    for (i = 0; i < own; ++i)
        if (!cd__fixed(p, i)) p->c[i] = t->d[i];
    s->released = released;
    s->rounding = rounding;
    return CD_OK;
}

CD_FN int cd__step_theta(cd_system *s, double dt, double theta, cd_method method) {
    cd__theta t;
    int st = cd__agree(s, cd__heavy_guard(s, dt, method), NULL);
    if (st || s->p.n == 0) return st;
    /* a step of 0 changes nothing: Euler's pass (in every method's work block)
       takes it, so that every method refuses the same non-finite state */
    if (dt == 0) return cd_step_euler(s, 0);
    t.x = cd__reals(s, 0); t.r = cd__reals(s, 1); t.z = cd__reals(s, 2);
    t.d = cd__reals(s, 3); t.q = cd__reals(s, 4); t.diag = cd__reals(s, 5);
    t.dt = dt; t.theta = theta; t.tdt = theta * dt;
    if ((st = cd__theta_scales(s, &t)) != CD_OK) return st;
    if ((st = cd__theta_rhs(s, &t)) != CD_OK) return st;
    if ((st = cd__cg(s, &t)) != CD_OK) return st;
    return cd__theta_commit(s, &t);
}

/* One implicit step of any dt. */
CD_FN int cd_step_backward_euler(cd_system *s, double dt) { return cd__step_theta(s, dt, 1.0, CD_BACKWARD_EULER); }
CD_FN int cd_step_crank_nicolson(cd_system *s, double dt) { return cd__step_theta(s, dt, 0.5, CD_CRANK_NICOLSON); }

/* ---- one step, and any dt ---------------------------------------------------------- */

/* One step of the chosen method. */
CD_FN int cd_step(cd_system *s, cd_method method, double dt) {
    switch (method) {
    case CD_EULER: return cd_step_euler(s, dt);
    case CD_RKL2: return cd_step_rkl2(s, dt);
    case CD_BACKWARD_EULER: return cd_step_backward_euler(s, dt);
    case CD_CRANK_NICOLSON: return cd_step_crank_nicolson(s, dt);
    default: return CD_ERR_BAD_METHOD;
    }
}

/* Advances by dt with the method: explicit Euler sub-cycles (the fewest equal
   steps <= dt_max, at most s->max_substeps: else CD_ERR_TOO_MUCH_WORK with
   nothing done), RKL2 takes one super-step (stages chosen for dt), the
   implicit methods one step. This is how a host runs diffusion inside a
   mechanical step (dt_mech > dt_max) or every k mechanical steps (dt = k
   dt_mech). Euler sets s->last_iterations to the sub-steps taken; when one
   after the first fails, the state is that after the ones before it. A dt
   of 0, or any dt when nothing exchanges, takes no sub-step but checks the
   state as a step of 0 does. */
CD_FN int cd_advance(cd_system *s, cd_method method, double dt) {
    double n_sub, h_exact;
    cd_real h;
    int k, n, st, plain = 0;
    if (method != CD_EULER) return cd_step(s, method, dt);
    st = cd__step_guard(s, 0);
    if (st == CD_OK) st = cd__check_settings(s, 0);
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st == CD_OK && (!(dt >= 0) || !(dt < HUGE_VAL))) st = CD_ERR_INVALID_ARGUMENT;
    if (st == CD_OK && s->p.n_ghost > 0) st = cd__check_roles(s); /* before the ranks agree */
    n_sub = 0;
    if (st == CD_OK) {
        n_sub = ceil(dt / s->dt_max);
        if (!(n_sub <= (double)s->max_substeps)) st = CD_ERR_TOO_MUCH_WORK;
        else if (n_sub > 1 && s->p.n_ghost > 0 && !s->comm.halo) st = CD_ERR_GHOST; /* stale ghosts */
    }
    if (s && s->p.n_ghost > 0) st = cd__agree(s, st, &n_sub); /* collective: the halo between sub-steps */
    if (st) return st;
    n = (int)n_sub;
    if (n == 0) { /* dt = 0, or nothing exchanges (dt_max = HUGE_VAL): one step of 0 */
        st = cd_step_euler(s, 0);
        s->last_iterations = 0;
        return st;
    }
    h_exact = dt / n;
    if (h_exact > CD__REAL_MAX) h_exact = CD__REAL_MAX;
    h = cd__not_above((cd_real)h_exact, s->dt_max);
    for (k = 0; k < n;) {
        const cd__rows *r = plain > 0 ? NULL : cd__rows_of(s);
        int ring = 0, depth = cd__rows_kernel(r) ? cd__deep_plan(s, r, n - k, &ring) : 0;
        if (depth >= 2) { /* several sub-steps in one pass; after a fault, one at a time */
            if (cd__deep(s, r, h, depth, ring) == CD_OK) {
                k += depth;
                continue;
            }
            plain = depth;
        }
        st = cd_step_euler(s, (double)h);
        if (st == CD_OK && k + 1 < n) st = cd__halo(s, s->p.c); /* the ghosts for the next sub-step */
        if (st != CD_OK) {
            s->last_iterations = k;
            return st;
        }
        ++k;
        if (plain > 0) --plain;
    }
    s->last_iterations = n;
    return CD_OK;
}

/* ---- read-back --------------------------------------------------------------------- */

/* The budgets and the last call's figures. CD_ERR_NON_FINITE when the amount
   held is not representable (out is then left as it was). */
CD_FN int cd_get_stats(const cd_system *s, cd_stats *out) {
    double held;
    int st = cd__check_views(s);
    if (st == CD_OK && !out) st = CD_ERR_INVALID_ARGUMENT;
    if (st) return st;
    held = cd__held(&s->p, s->p.c);
    if (!cd__finite(held) || !cd__finite(held + s->released - s->rounding)) return CD_ERR_NON_FINITE;
    out->held = held;
    out->released = s->released;
    out->rounding = s->rounding;
    out->total = held + s->released - s->rounding;
    out->dt_max = s->dt_max;
    out->last_iterations = s->last_iterations;
    return CD_OK;
}

/* The text of any status (its name, then what it means). */
CD_FN const char *cd_status_message(int status) {
    switch (status) {
#define CD__CASE(name, value, text) case value: return #name ": " text;
        CD__STATUS_LIST(CD__CASE)
#undef CD__CASE
    default: return "unknown coaldiff status";
    }
}

/* ---- exposure of a breaking sample --------------------------------------------------- */

/* No surface, nothing added on opening: set what your model needs. */
CD_FN cd_exposure cd_default_exposure(void) {
    cd_exposure e;
    memset(&e, 0, sizeof e);
    return e;
}

/* The paper's surface rule for a packing of coordination z: k_surface[i] =
   (z - links of i) g, the conductance of the faces a particle of the intact
   sample has to the outside (z = 6 for the hexagonal packing of disks, 12 for
   FCC spheres). Counts every link of s->l; CD_ERR_COORDINATION when a
   particle has more than z. Uses the work block (n ints); writes k_surface
   only on success. */
CD_FN int cd_surface_from_coordination(const cd_system *s, int z, double g, cd_real *k_surface) {
    int *count, i, k, st = cd__check_views(s);
    if (st == CD_OK && (z < 0 || (s->p.n > 0 && !k_surface))) st = CD_ERR_INVALID_ARGUMENT;
    if (st == CD_OK && !cd__finite(g)) st = CD_ERR_NON_FINITE;
    if (st == CD_OK && g < 0) st = CD_ERR_NEGATIVE_CONDUCTANCE;
    if (st == CD_OK && !(g * z <= CD__REAL_MAX)) st = CD_ERR_NON_FINITE;
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st || s->p.n == 0) return st;
    count = (int *)(void *)cd__scratch(s);
    memset(count, 0, sizeof(int) * (size_t)s->p.n);
    for (k = 0; k < s->l.n; ++k) {
        int a = s->l.i[k], b = s->l.j[k];
        if ((unsigned)a >= (unsigned)s->p.n || (unsigned)b >= (unsigned)s->p.n) return CD_ERR_INDEX_RANGE;
        if (++count[a] > z || ++count[b] > z) return CD_ERR_COORDINATION;
    }
    for (i = 0; i < s->p.n; ++i) k_surface[i] = (cd_real)((double)(z - count[i]) * g);
    return CD_OK;
}

/* The exposure's writable arrays are the ones the views read. */
CD_FN int cd__exposure_views(const cd_system *s, const cd_exposure *e) {
    if (!e) return CD_ERR_INVALID_ARGUMENT;
    if (s->p.n > 0 && (!e->k_env || !e->role || e->k_env != s->p.k_env || e->role != s->p.role))
        return CD_ERR_INVALID_ARGUMENT;
    return CD_OK;
}

/* The intact sample: k_env = k_surface for every non-fixed particle, CD_EXPOSED
   where it is > 0, CD_FREE where it is 0 (fixed particles stay as they are).
   Validates all of it first (finite, >= 0, c_env present where needed).
   Leaves s->dt_max = 0: call cd_prepare next. */
CD_FN int cd_expose_surface(cd_system *s, const cd_exposure *e) {
    int i, st = cd__check_views(s);
    if (st == CD_OK) st = cd__exposure_views(s, e);
    for (i = 0; st == CD_OK && i < s->p.n; ++i) {
        cd_real ks = e->k_surface ? e->k_surface[i] : 0;
        if (e->role[i] > CD_EXPOSED) st = CD_ERR_BAD_ROLE;
        else if (e->role[i] == CD_FIXED) continue;
        else if ((st = cd__check_g(ks)) == CD_OK && ks > 0 && !s->p.c_env) st = CD_ERR_NO_ENVIRONMENT;
    }
    if (st) return st;
    for (i = 0; i < s->p.n; ++i) {
        cd_real ks = e->k_surface ? e->k_surface[i] : 0;
        if (e->role[i] == CD_FIXED) continue;
        e->k_env[i] = ks;
        e->role[i] = (unsigned char)(ks > 0 ? CD_EXPOSED : CD_FREE);
    }
    s->dt_max = 0;
    return CD_OK;
}

CD_FN cd_real cd__open_side(const cd_exposure *e, const cd_real *side, int k) {
    return side ? side[k] : e->open_all;
}

/* The list is valid (indices, opening conductances) and names a closed link. */
CD_FN int cd__check_openings(const cd_system *s, const cd_exposure *e, const int *links, int count, int *any) {
    int m, st;
    *any = 0;
    for (m = 0; m < count; ++m) {
        int k = links[m];
        if (k < 0 || k >= s->l.n) return CD_ERR_INDEX_RANGE;
        if (e->g[k] == 0) continue;
        if ((st = cd__check_g(cd__open_side(e, e->open_i, k))) != CD_OK) return st;
        if ((st = cd__check_g(cd__open_side(e, e->open_j, k))) != CD_OK) return st;
        *any = 1;
    }
    return CD_OK;
}

/* Adds to the row sums d what opening the listed links adds to a side: its
   opening conductance, and k_env itself where the particle becomes exposed
   (once per link: an upper bound when it has several). */
CD_FN int cd__open_rows(const cd_system *s, const cd_exposure *e, const int *links, int count, double *d) {
    int m, side, st;
    for (m = 0; m < count; ++m) {
        int k = links[m];
        if (e->g[k] == 0) continue;
        for (side = 0; side < 2; ++side) {
            int a = side ? s->l.j[k] : s->l.i[k];
            if (e->role[a] == CD_FIXED) continue;
            if (e->role[a] != CD_EXPOSED) {
                if ((st = cd__check_g(e->k_env[a])) != CD_OK) return st;
                d[a] += (double)e->k_env[a];
            }
            d[a] += (double)cd__open_side(e, side ? e->open_j : e->open_i, k);
        }
    }
    return CD_OK;
}

/* Every row a listed link touches stays a factor 2 inside the real range, and
   its limit above 0: then the new k_env values are finite and cd_prepare
   after the opening cannot fail. */
CD_FN int cd__open_margin(const cd_system *s, const int *links, int count, const double *d) {
    int m, side;
    for (m = 0; m < count; ++m)
        for (side = 0; side < 2; ++side) {
            int a = side ? s->l.j[links[m]] : s->l.i[links[m]];
            if (cd__fixed(&s->p, a) || d[a] == 0) continue;
            if (!(d[a] <= CD__REAL_MAX / 2)) return CD_ERR_NON_FINITE;
            if (!(cd__round_down((double)cd__measure(&s->p, a) / (2 * d[a])) > 0)) return CD_ERR_NO_STABLE_STEP;
        }
    return CD_OK;
}

/* The rows' copy of each listed link's conductance set to its present g, in
   place, on both of its entries: what cd__rows_build would write, since the
   rows' layout depends on the links' particles alone, not on g (entry e of
   particle i0 + t of a run reads gc[gof[e0 + e] + t], the g of its link).
   A link's entry in particle a's row is the one whose offset is that of its
   other particle; 0 when the block holds no rows for the present views, a
   run fails cd__run_ok, or an offset is not found exactly once (a duplicate
   link: then the caller builds the rows). */
CD_FN int cd__rows_open(const cd_system *s, const int *links, int count) {
    const cd__rows *r = cd__rows_of(s);
    cd__pass x;
    cd_real *gc;
    int m, side, e;
    if (!r || !s->l.g) return 0;
    cd__pass_init(&x, s, r, s->p.c, 0);
    gc = (cd_real *)(void *)((char *)s->work + r->gc);
    for (m = 0; m < count; ++m)
        for (side = 0; side < 2; ++side) {
            int k = links[m], a = side ? s->l.j[k] : s->l.i[k], o = (side ? s->l.i[k] : s->l.j[k]) - a;
            int q = x.bmap[a / CD__BLOCK], found = -1, hits = 0;
            if (q < 0 || q >= x.nruns) return 0;
            while (q < x.nruns - 1 && x.runs[q].i0 + x.runs[q].len <= a) ++q;
            if (!cd__run_ok(&x, q, a)) return 0;
            for (e = 0; e < x.runs[q].d; ++e)
                if (x.off[x.runs[q].e0 + e] == o) { found = e; ++hits; }
            if (hits != 1) return 0;
            gc[(size_t)x.gof[x.runs[q].e0 + found] + (size_t)(a - x.runs[q].i0)] = s->l.g[k];
        }
    return 1;
}

/* Opens the listed links (the bonds that broke): each with g[k] != 0 gets
   g[k] = 0, k_env[i] += open_i[k] and k_env[j] += open_j[k] (or open_all),
   and both ends become CD_EXPOSED (fixed ends stay as they are). Links
   already open (g = 0) are skipped, so a list may repeat them. Then s->dt_max
   is recomputed (cd_prepare, without the reduce hook: this rank's limit) and
   the link rows cd_prepare built for these views get the opened links' g = 0
   in place (other changes to g or the measures still need cd_prepare). Needs per-link conductances (s->l.g, = e->g).
   Everything is validated before anything is written (as cd_prepare does,
   and the rows the opening changes); *opened (if not NULL): how many links
   were opened. Uses the work block. */
CD_FN int cd_open_links(cd_system *s, const cd_exposure *e, const int *links, int count, int *opened) {
    double *d, dt = 0;
    int m, side, any = 0, n_open = 0, rows, st = cd__check_views(s);
    if (st == CD_OK) st = cd__exposure_views(s, e);
    if (st == CD_OK && (count < 0 || (count > 0 && !links) || (s->l.n > 0 && (!e->g || e->g != s->l.g))))
        st = CD_ERR_INVALID_ARGUMENT;
    if (st == CD_OK) st = cd__work_status(s, CD_EULER);
    if (st == CD_OK) st = cd__check_openings(s, e, links, count, &any);
    if (st == CD_OK && any && (!s->p.k_env || !s->p.c_env)) st = CD_ERR_NO_ENVIRONMENT;
    if (st || !any) {
        if (st == CD_OK && opened) *opened = 0;
        return st;
    }
    rows = cd__rows_of(s) != NULL; /* built for these views: patched below, not built again */
    d = (double *)(void *)cd__scratch(s);
    st = cd__row_sums(s, d); /* the present state, as cd_prepare sees it */
    if (st == CD_OK && !(cd__round_down(cd__limit(s, d)) > 0)) st = CD_ERR_NO_STABLE_STEP;
    if (st == CD_OK) st = cd__open_rows(s, e, links, count, d);
    if (st == CD_OK) st = cd__open_margin(s, links, count, d);
    if (st) return st;
    for (m = 0; m < count; ++m) {
        int k = links[m];
        if (e->g[k] == 0) continue;
        e->g[k] = 0;
        for (side = 0; side < 2; ++side) {
            int a = side ? s->l.j[k] : s->l.i[k];
            if (e->role[a] == CD_FIXED) continue;
            e->k_env[a] = e->k_env[a] + cd__open_side(e, side ? e->open_j : e->open_i, k);
            e->role[a] = CD_EXPOSED;
        }
        ++n_open;
    }
    if (opened) *opened = n_open;
    if (!rows) return cd__prepare(s, 0); /* this rank's limit: a distributed host calls cd_prepare on every rank */
    if ((st = cd__stable_dt(s, &dt, 0)) != CD_OK) return st;
    s->dt_max = cd__round_down(dt);
    if (!cd__rows_open(s, links, count)) cd__rows_build(s);
    return CD_OK;
}

/* ---- Crank: the plane sheet ----------------------------------------------- */

#define CD__PI 3.14159265358979323846

/* Of the first nterms terms whose exponent is k^2 pi^2 tau with k = step m +
   offset (m = 0, 1, ...), how many can be nonzero: beyond k^2 pi^2 tau > 746,
   e^{-k^2 pi^2 tau} is 0 in double. */
CD_FN int cd__terms_nonzero(double tau, int nterms, double step) {
    double cut;
    if (!(tau > 0)) return nterms;
    cut = sqrt(746 / tau) / (CD__PI * step) + 2;
    return cut < nterms ? (int)cut : nterms;
}

/* eq. 6 with the first nterms odd harmonics (2m+1, m = 0..nterms-1); tau = D t / l^2.
   0 for tau < 0. */
CD_FN double cd_sheet_loss_terms(double tau, int nterms) {
    double sum = 0;
    int m;
    if (tau != tau) return tau;
    if (tau < 0) return 0;
    for (m = cd__terms_nonzero(tau, nterms, 2) - 1; m >= 0; --m) { /* smallest terms first */
        double k = 2.0 * m + 1;
        sum += exp(-k * k * CD__PI * CD__PI * tau) / (k * k);
    }
    return 1 - 8 / (CD__PI * CD__PI) * sum;
}

/* Bound on what eq. 6 omits after nterms terms (nterms < 0 counts as 0);
   HUGE_VAL for tau <= 0, where the series converges too slowly to bound. */
CD_FN double cd_sheet_loss_tail(double tau, int nterms) {
    double k = 2.0 * (nterms > 0 ? nterms : 0) + 1, ratio;
    if (tau != tau) return tau;
    if (!(tau > 0)) return HUGE_VAL;
    ratio = exp(-4 * k * CD__PI * CD__PI * tau);
    return 8 / (CD__PI * CD__PI) * exp(-k * k * CD__PI * CD__PI * tau) / (k * k * (1 - ratio));
}

/* ierfc(x) = integral of erfc from x to infinity = e^{-x^2}/sqrt(pi) - x erfc(x)
   (0 at x = inf, inf at x = -inf). */
CD_FN double cd_ierfc(double x) {
    if (x == HUGE_VAL) return 0;
    return exp(-x * x) / sqrt(CD__PI) - x * erfc(x);
}

/* Crank 4.20, the short-time form of eq. 6, with nterms image terms (those
   with n / (2 sqrt tau) > 30, where ierfc is 0, are skipped). 0 for tau <= 0,
   1 for tau = inf. */
CD_FN double cd_sheet_loss_short(double tau, int nterms) {
    double s = 0, r, cut;
    int n;
    if (tau != tau) return tau;
    if (tau <= 0) return 0;
    if (tau == HUGE_VAL) return 1;
    r = sqrt(tau);
    cut = 60 * r + 2;
    if (cut < nterms) nterms = (int)cut;
    for (n = nterms; n >= 1; --n) s += (n % 2 ? -1.0 : 1.0) * cd_ierfc(n / (2 * r));
    return 4 * r * (1 / sqrt(CD__PI) + 2 * s);
}

/* Below this tau the short-time series needs fewer terms than eq. 6. */
#define CD_SHEET_SHORT_TAU 0.05

/* M_t / M_inf to absolute accuracy tol (tol >= 1e-16 is meaningful; <= 0 or
   NaN means 1e-16). 0 for tau <= 0. */
CD_FN double cd_sheet_loss(double tau, double tol) {
    int n;
    if (tau != tau) return tau;
    if (tau <= 0) return 0;
    if (!(tol > 0)) tol = 1e-16;
    if (tau < CD_SHEET_SHORT_TAU) {
        double r = sqrt(tau);
        for (n = 0; n < 1000; ++n) /* first omitted term 8 sqrt(tau) ierfc((n+1)/(2 sqrt tau)) */
            if (8 * r * cd_ierfc((n + 1) / (2 * r)) < tol) break;
        return cd_sheet_loss_short(tau, n);
    }
    for (n = 1; n < 100000; ++n)
        if (cd_sheet_loss_tail(tau, n) < tol) break;
    return cd_sheet_loss_terms(tau, n);
}

/* d(M_t/M_inf)/d tau from eq. 6 with nterms terms. */
CD_FN double cd__sheet_loss_rate(double tau, int nterms) {
    double sum = 0;
    int m;
    for (m = nterms - 1; m >= 0; --m) {
        double k = 2.0 * m + 1;
        sum += exp(-k * k * CD__PI * CD__PI * tau);
    }
    return 8 * sum;
}

/* eq. 7 with the power 9 (Crank 4.3): an approximation of the half time. */
CD_FN double cd_sheet_half_tau_closed(void) {
    double p = CD__PI * CD__PI / 16;
    return -log(p - pow(p, 9) / 9) / (CD__PI * CD__PI);
}

/* The exact half time: the root of eq. 6 = 1/2, tau_1/2 = D t_1/2 / l^2.
   Newton from the closed form; near tau = 0.049 twelve terms leave < 1e-30. */
CD_FN double cd_sheet_half_tau(void) {
    double tau = cd_sheet_half_tau_closed();
    int it;
    for (it = 0; it < 20; ++it) {
        double f = cd_sheet_loss_terms(tau, 12) - 0.5;
        double step = f / cd__sheet_loss_rate(tau, 12);
        tau -= step;
        if (fabs(step) < 1e-17 * tau) break;
    }
    return tau;
}

/* The profiles sum in c / 2^e, 2^e the power of
   two just above the largest finite |c| when that is above 1e300 (else e = 0:
   the sums are those of c itself). Their terms reach 8 |c|, which overflows
   for |c| near DBL_MAX where the answer, between the values it weighs, does
   not. Scaling by 2^e loses only what lies far below the answer's last digit. */
CD_FN int cd__profile_exp(double a, double b, double c) {
    double m = fabs(a);
    int e = 0;
    if (fabs(b) > m) m = fabs(b);
    if (fabs(c) > m) m = fabs(c);
    if (m > 1e300 && m - m == 0) (void)frexp(m, &e);
    return e;
}

/* eq. 5 (corrected) at xi = x/l in [0,1], tau = D t / l^2, harmonics n = 1..nterms.
   Outside the sheet the boundary values (C1 for xi < 0, C2 for xi > 1); for
   tau < 0 the initial profile (C0 inside, C1 and C2 at the faces). */
CD_FN double cd_sheet_profile(double xi, double tau, double c0, double c1, double c2, int nterms) {
    double c;
    int n, e;
    if (xi != xi || tau != tau || c0 != c0 || c1 != c1 || c2 != c2) return (double)NAN;
    if (xi <= 0 || xi >= 1) return xi <= 0 ? c1 : c2;
    if (tau < 0) return c0;
    e = cd__profile_exp(c0, c1, c2);
    c0 = ldexp(c0, -e); c1 = ldexp(c1, -e); c2 = ldexp(c2, -e);
    c = c1 + (c2 - c1) * xi;
    for (n = cd__terms_nonzero(tau, nterms, 1); n >= 1; --n) {
        double odd = n % 2 ? 1.0 : 0.0, sign = n % 2 ? -1.0 : 1.0;
        double coef = 2 * (c2 * sign - c1) / (n * CD__PI) + odd * 4 * c0 / (n * CD__PI);
        c += coef * sin(n * CD__PI * xi) * exp(-(double)n * n * CD__PI * CD__PI * tau);
    }
    return ldexp(c, e);
}

/* ---- Crank: the cylinder, and the Bessel functions it needs ------------------

   CRANK'S CYLINDER (plain double, independent of CD_REAL)
   Infinite cylinder 0 <= r < a, surface held at C1, C0 inside at t = 0,
   tau = D t / a^2, rho = r / a (Crank, The Mathematics of Diffusion, 2nd ed., 5.3.1);
   alpha_n = n-th positive root of J0 (cd_bessel_j0_zero):
     profile   C = C1 - 2 (C1-C0) sum_n e^{-alpha_n^2 tau} J0(alpha_n rho) / (alpha_n J1(alpha_n))
                                          (Crank 5.22, paper eq. 11, cd_cylinder_profile)
     loss      M_t/M_inf = 1 - sum_n (4/alpha_n^2) e^{-alpha_n^2 tau}   (Crank 5.52)
     short t   M_t/M_inf = sum_k 2 c_k tau^{(k+1)/2} / Gamma((k+3)/2)
                         = (4/sqrt(pi)) tau^{1/2} - tau - tau^{3/2}/(3 sqrt(pi)) - tau^2/8
                           - 5 tau^{5/2}/(24 sqrt(pi)) - 13 tau^3/(96) - ...   (5.23 extended)
               Derivation: the Laplace transform of M_t/M_inf is 2 I1(q)/(q^3 I0(q)),
               q = sqrt(p). r = I1/I0 obeys r' = 1 - r/q - r^2, so r ~ sum_k c_k q^{-k} with
               c_0 = 1, 2 c_m = (m-2) c_{m-1} - sum_{i=1}^{m-1} c_i c_{m-i}
               (c = 1, -1/2, -1/8, -1/8, -25/128, -13/32, ...); term by term inversion of
               p^{-(k+3)/2} gives t^{(k+1)/2}/Gamma((k+3)/2). Crank's three terms are k = 0..2.
               After K terms the error is O(tau^{(K+1)/2}) (the expansion is asymptotic,
               beyond it only e^{-1/tau}-small terms); every c_k (k >= 1) is negative and,
               measured against the Bessel series in 60-digit arithmetic for tau <= 0.01
               and K = 2..40, the error has the sign of the first omitted term and is
               1.0 to 1.8 times its size (1.8 at tau = 0.01). cd_cylinder_loss uses
               2 x the first omitted term as its error estimate.
     half time tau_1/2 = 0.0630... (root of 5.52 = 1/2, cd_cylinder_half_tau)
   Truncation of 5.52: the zeros satisfy alpha_n > (n - 1/4) pi for every n. Proof: with
   J0 = M cos(theta), Y0 = M sin(theta) the Wronskian gives M^2 theta' = 2/(pi x), and
   Nicholson's formula M^2 = (8/pi^2) int_0^inf K0(2x sinh t) dt becomes, with s = 2x sinh t,
   (pi x/2) M^2 = (4x/pi) int_0^inf K0(s) ds / sqrt(s^2 + 4x^2) < (2/pi) int_0^inf K0 = 1.
   So theta' > 1: theta(x) - x increases to its limit -pi/4, theta(x) < x - pi/4, and
   theta = (n - 1/2) pi at the n-th zero (theta(0+) = -pi/2), so alpha_n > (n - 1/4) pi.
   With beta(s) = (s - 1/4) pi, f(s) = 4 e^{-beta^2 tau} / beta^2 is decreasing and bounds
   the n-th term, so the terms after N sum to at most f(N+1) + int_{N+1}^inf f(s) ds, i.e.
   with b = (N + 3/4) pi (the bound for the root alpha_{N+1}),
       4 e^{-b^2 tau} / b^2 + (4/pi) int_b^inf e^{-tau beta^2} / beta^2 dbeta
         <= 4 e^{-b^2 tau} / b^2 + (4/pi) min(1/b, sqrt(pi/tau) erfc(b sqrt(tau)) / (2 b^2))
   (cd_cylinder_loss_tail; it underflows to 0 where it is below 1e-308). Splitting off
   f(N+1) keeps it tight at large tau too: against the omitted terms (GSL's roots),
   bound / omitted <= 2.2 for tau in [0, 3], N in [0, 1000].
   Which series where (cd_cylinder_loss(tau, tol)):
     tau <= CD_CYLINDER_SHORT_TAU = 0.01: the short-time series, with the fewest terms
       (<= 40) whose estimate 2 x first omitted term is below tol; 40 terms leave < 1e-25
       there; tol = 1e-16 takes 19 terms at tau = 0.01, 10 at 1e-3, 5 at 1e-6.
     tau > 0.01: 5.52 with the fewest terms whose tail bound is below tol (at most
       CD_CYLINDER_MAX_TERMS = 5000); tol = 1e-16 takes 18 terms at 0.01, 6 at 0.1, 3 at 1.
   Measured (tests/test_cylinder.c): cd_cylinder_loss(tau, tol) is within tol of 5.52 on
   GSL's roots for tau in [1e-8, 10] (6.8e-15 at tol 1e-14); it agrees to 1.2e-11 with a
   Richardson-extrapolated method-of-lines solution at tau = 0.01 .. 0.3, and the profile
   to 3.4e-11 at tau = 0.05; the 40-term short series and 5.52 agree to 2.1e-16 on
   [1e-6, 0.01]; Crank's three terms are off by 1.3e-9, 1.3e-7, 1.4e-5 at tau = 1e-4,
   1e-3, 1e-2. The profile at tau = 0 converges slowly (like 1/N): 5e-5 off C0 with
   20000 terms at rho in [0.1, 0.9].

   BESSEL FUNCTIONS J0, J1 (cd_bessel_j0, cd_bessel_j1, no GSL)
     |x| < 1        power series (terms decrease from the first: no cancellation);
     1 <= |x| < 17  Miller's backward recurrence J_{k-1} = (2k/x) J_k - J_{k+1} from
                    k = x + 40, normalised by 1 = J0 + 2 (J2 + J4 + ...);
     |x| >= 17      Hankel's expansion (DLMF 10.17.3) with cos, sin of x itself:
                    J0 = (P0 (cos x + sin x) - Q0 (sin x - cos x)) / sqrt(pi x),
                    J1 = (P1 (sin x - cos x) + Q1 (sin x + cos x)) / sqrt(pi x);
                    P, Q summed to the smallest term (its remainder is below the first
                    omitted term, 2e-16 at x = 17 and 3e-17 at x = 18).
   The switch at 17, measured against GSL (1e5 points per interval, max |diff| in units
   of sqrt(2/(pi x))): Miller 1.5e-15 to 1.8e-15 all over [12, 20]; Hankel 7e-15 on
   [15, 16], 1.8e-15 on [16, 17], 7e-16 on [17, 20].
   Measured (25000 random points, 40-digit mpmath reference): absolute error <= 2.9e-16
   on [0, 40], <= 5e-17 on [40, 3200]; relative error <= 1e-14 where |J| > 0.1 sqrt(2/(pi x))
   (only near the zeros is the error relative to |J| larger: it is absolute there).
   Against GSL on a 1e6 point grid of [0, 1000]: |diff| <= 4.4e-16 (tests/test_cylinder.c).
   Zeros of J0 (cd_bessel_j0_zero): McMahon's expansion (DLMF 10.21.19, four terms) then
   Newton (J0' = -J1) to |step| < 1e-15 x; measured relative error <= 1.1e-16 for
   n <= 1000 (mpmath; GSL's roots polished by a Newton step), and within 1.8e-15 (GSL's
   own error) of gsl_sf_bessel_zero_J0 for n <= 100000.
*/

/* ---- Bessel functions J0, J1 (no GSL) ---------------------------------------- */

/* Power series, |x| < 1: J0 = sum (-x^2/4)^k/(k!)^2, J1 = (x/2) sum (-x^2/4)^k/(k!(k+1)!). */
CD_FN void cd__bessel_series(double x, double *j0, double *j1) {
    double y = -x * x / 4, t0 = 1, s0 = 1, t1 = x / 2, s1 = x / 2;
    int k;
    for (k = 1; k < 30; ++k) {
        t0 *= y / ((double)k * k);
        t1 *= y / ((double)k * (k + 1));
        s0 += t0;
        s1 += t1;
        if (fabs(t0) < 1e-17 && fabs(t1) < 1e-17 * fabs(s1)) break;
    }
    *j0 = s0;
    *j1 = s1;
}

/* Miller's backward recurrence, 1 <= x < 17 (start at k = x + 40: the start's error
   is then at the rounding level up to x = 30). 2k/x is rounded per step: a single rounded 2/x
   would act as a coherent shift of x and triple the error. */
CD_FN void cd__bessel_miller(double x, double *j0, double *j1) {
    int k, n = 2 * (int)((x + 40) / 2);
    double jp = 0, j = 1e-30, sum = 0; /* j = J_k, jp = J_{k+1}, unnormalised */
    for (k = n; k >= 1; --k) {
        double jm = (2.0 * k / x) * j - jp;
        jp = j;
        j = jm;
        if (k % 2) sum += 2 * j; /* j is J_{k-1}, k-1 even */
        if (fabs(j) > 1e250) { j *= 1e-250; jp *= 1e-250; sum *= 1e-250; }
    }
    sum -= j; /* J0 was counted twice */
    *j0 = j / sum;
    *j1 = jp / sum;
}

/* Hankel's P and Q for mu = 4 nu^2, summed while the terms decrease, to 1e-17. */
CD_FN void cd__bessel_hankel(double x, double mu, double *p, double *q) {
    double t = 1, P = 1, Q = 0;
    int k;
    for (k = 1; k < 60; ++k) {
        double tn = t * (mu - (2.0 * k - 1) * (2.0 * k - 1)) / (8.0 * k * x);
        if (fabs(tn) >= fabs(t)) break;
        t = tn;
        if (k % 2) Q += k % 4 == 1 ? t : -t;
        else P += k % 4 == 0 ? t : -t;
        if (fabs(t) < 1e-17) break;
    }
    *p = P;
    *q = Q;
}

/* J0 and J1 of x >= 0 together. */
CD_FN void cd__bessel_j01(double x, double *j0, double *j1) {
    if (x < 1) cd__bessel_series(x, j0, j1);
    else if (x < 17) cd__bessel_miller(x, j0, j1);
    else if (x - x != 0) { /* +inf */
        *j0 = 0;
        *j1 = 0;
    } else {
        double p, q, c = cos(x), s = sin(x), r = 1 / sqrt(CD__PI * x);
        cd__bessel_hankel(x, 0, &p, &q);
        *j0 = (p * (c + s) - q * (s - c)) * r;
        cd__bessel_hankel(x, 4, &p, &q);
        *j1 = (p * (s - c) + q * (s + c)) * r;
    }
}

/* Bessel function J0(x), any real x (even); NaN for NaN. */
CD_FN double cd_bessel_j0(double x) {
    double j0, j1;
    if (x != x) return x;
    cd__bessel_j01(fabs(x), &j0, &j1);
    return j0;
}

/* Bessel function J1(x), any real x (odd); NaN for NaN. */
CD_FN double cd_bessel_j1(double x) {
    double j0, j1;
    if (x != x) return x;
    cd__bessel_j01(fabs(x), &j0, &j1);
    return x < 0 ? -j1 : j1;
}

/* The n-th positive root of J0 (n >= 1; 0 for n < 1, which has none): McMahon's expansion in
   b = (n - 1/4) pi, j = b + 1/(8b) - 124/(3 (8b)^3) + 120928/(15 (8b)^5)
   - 401743168/(105 (8b)^7) (error 3e-3 at n = 1, 1e-12 at n = 10), then Newton. */
CD_FN double cd_bessel_j0_zero(int n) {
    double b, e, x;
    int it;
    if (n < 1) return 0;
    b = (n - 0.25) * CD__PI;
    e = 1 / (8 * b);
    x = b + e * (1 + e * e * (-124.0 / 3 + e * e * (120928.0 / 15 - e * e * (401743168.0 / 105))));
    for (it = 0; it < 10; ++it) {
        double j0, j1, step;
        cd__bessel_j01(x, &j0, &j1);
        step = j0 / j1; /* Newton: x - J0/J0', J0' = -J1 */
        x += step;
        if (fabs(step) < 1e-15 * x) break;
    }
    return x;
}

/* The first n roots of J0 into alpha[0..n-1]. Returns CD_OK, or
   CD_ERR_INVALID_ARGUMENT for n < 0 or a NULL alpha with n > 0. */
CD_FN int cd_bessel_j0_zeros(int n, double *alpha) {
    int k;
    if (n < 0 || (n > 0 && !alpha)) return CD_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; ++k) alpha[k] = cd_bessel_j0_zero(k + 1);
    return CD_OK;
}

/* ---- Crank: the cylinder ------------------------------------------------------ */

/* Below this tau cd_cylinder_loss uses the short-time series. */
#define CD_CYLINDER_SHORT_TAU 0.01
/* The most terms cd_cylinder_loss_short uses. */
#define CD_CYLINDER_SHORT_MAX 40
/* The most terms of 5.52 cd_cylinder_loss uses. */
#define CD_CYLINDER_MAX_TERMS 5000

/* How many of the first nterms roots matter at tau: beyond n with
   ((n - 1/4) pi)^2 tau > 746, e^{-alpha_n^2 tau} is 0 in double. */
CD_FN int cd__cylinder_terms_used(double tau, int nterms) {
    double cut;
    if (!(tau > 0)) return nterms;
    cut = sqrt(746 / tau) / CD__PI + 1.25;
    return cut < nterms ? (int)cut : nterms;
}

/* Crank 5.52 with the first nterms roots, smallest terms first. 0 for tau < 0. */
CD_FN double cd_cylinder_loss_terms(double tau, int nterms) {
    double sum = 0;
    int n;
    if (tau != tau) return tau;
    if (tau < 0) return 0;
    for (n = cd__cylinder_terms_used(tau, nterms); n >= 1; --n) {
        double a = cd_bessel_j0_zero(n);
        sum += 4 / (a * a) * exp(-a * a * tau);
    }
    return 1 - sum;
}

/* Upper bound on what 5.52 omits after nterms terms (derivation in the doc block):
   with b = (nterms + 3/4) pi, 4 e^{-b^2 tau}/b^2 + (4/pi) min(1/b, sqrt(pi/tau)
   erfc(b sqrt tau)/(2 b^2)); nterms < 0 counts as 0, tau < 0 as 0. */
CD_FN double cd_cylinder_loss_tail(double tau, int nterms) {
    double b, first, rest;
    if (tau != tau) return tau;
    if (tau < 0) tau = 0;
    b = ((nterms > 0 ? nterms : 0) + 0.75) * CD__PI;
    first = 4 * exp(-b * b * tau) / (b * b);
    rest = 1 / b;
    if (tau > 0) {
        double e = sqrt(CD__PI / tau) * erfc(b * sqrt(tau)) / (2 * b * b);
        if (e < rest) rest = e;
    }
    return first + 4 / CD__PI * rest;
}

/* The terms 2 c_k tau^{(k+1)/2} / Gamma((k+3)/2), k = 0..n-1 (n <= CD_CYLINDER_SHORT_MAX + 1),
   of the short-time series; c_k from the Riccati recurrence of I1/I0 (doc block). */
CD_FN void cd__cylinder_short_terms(double tau, int n, double *term) {
    double c[CD_CYLINDER_SHORT_MAX + 1], g0 = sqrt(CD__PI) / 2, g1 = 1, r = sqrt(tau), pw = r;
    int k, i;
    for (k = 0; k < n; ++k) {
        double g;
        if (k == 0) c[0] = 1;
        else {
            double s = 0;
            for (i = 1; i < k; ++i) s += c[i] * c[k - i];
            c[k] = ((k - 2) * c[k - 1] - s) / 2;
        }
        if (k >= 2) { /* Gamma((k+3)/2) = ((k+1)/2) Gamma((k+1)/2) */
            double gn = g0 * (k + 1) / 2;
            g0 = g1;
            g1 = gn;
        }
        g = k == 0 ? g0 : g1;
        term[k] = 2 * c[k] * pw / g;
        pw *= r;
    }
}

/* The short-time series with nterms terms (0..CD_CYLINDER_SHORT_MAX; more are
   treated as CD_CYLINDER_SHORT_MAX): Crank 5.23 for nterms = 3. 0 for tau < 0,
   1 for tau = inf; an asymptotic series, it diverges (down to -inf) for tau
   far above CD_CYLINDER_SHORT_TAU. */
CD_FN double cd_cylinder_loss_short(double tau, int nterms) {
    double term[CD_CYLINDER_SHORT_MAX + 1], sum = 0;
    int k;
    if (tau != tau) return tau;
    if (tau < 0) return 0;
    if (tau == HUGE_VAL) return 1;
    if (nterms > CD_CYLINDER_SHORT_MAX) nterms = CD_CYLINDER_SHORT_MAX;
    if (nterms < 1) return 0;
    cd__cylinder_short_terms(tau, nterms, term);
    for (k = nterms - 1; k >= 0; --k) sum += term[k];
    return sum;
}

/* M_t / M_inf to absolute accuracy tol (tol >= 1e-16 is meaningful; <= 0 means 1e-16).
   tau <= CD_CYLINDER_SHORT_TAU: the short-time series with the fewest terms whose
   error estimate (2 x the first omitted term) is below tol; above it (or if 40 terms
   do not suffice) 5.52 with the fewest terms whose tail bound is below tol, at most
   CD_CYLINDER_MAX_TERMS. 0 for tau <= 0. */
CD_FN double cd_cylinder_loss(double tau, double tol) {
    int n;
    if (tau != tau) return tau;
    if (tau <= 0) return 0;
    if (!(tol > 0)) tol = 1e-16;
    if (tau <= CD_CYLINDER_SHORT_TAU) {
        double term[CD_CYLINDER_SHORT_MAX + 1];
        cd__cylinder_short_terms(tau, CD_CYLINDER_SHORT_MAX + 1, term);
        for (n = 1; n <= CD_CYLINDER_SHORT_MAX; ++n)
            if (2 * fabs(term[n]) < tol) return cd_cylinder_loss_short(tau, n);
    }
    for (n = 1; n < CD_CYLINDER_MAX_TERMS; ++n)
        if (cd_cylinder_loss_tail(tau, n) < tol) break;
    return cd_cylinder_loss_terms(tau, n);
}

/* Crank 5.22 at rho = r/a in [0,1], tau = D t / a^2, with the first nterms roots
   (at tau = 0 the series converges slowly, like 1/nterms, and not at rho = 1).
   rho < 0 counts as |rho|; outside the cylinder (rho > 1) C1; for tau < 0
   the initial profile (C0 inside, C1 at rho = 1). */
CD_FN double cd_cylinder_profile(double rho, double tau, double c0, double c1, int nterms) {
    double sum = 0;
    int n, e;
    if (rho != rho || tau != tau || c0 != c0 || c1 != c1) return (double)NAN;
    rho = fabs(rho);
    if (rho > 1) return c1;
    if (tau < 0) return rho < 1 ? c0 : c1;
    for (n = cd__cylinder_terms_used(tau, nterms); n >= 1; --n) {
        double a = cd_bessel_j0_zero(n), j0, j1, jr, unused;
        cd__bessel_j01(a, &j0, &j1);
        cd__bessel_j01(a * rho, &jr, &unused);
        sum += exp(-a * a * tau) * jr / (a * j1);
    }
    e = cd__profile_exp(c0, c1, 0); /* scaled: see cd__profile_exp */
    c0 = ldexp(c0, -e); c1 = ldexp(c1, -e);
    return ldexp(c1 - 2 * (c1 - c0) * sum, e);
}

/* The half time tau_1/2 = D t_1/2 / a^2: the root of 5.52 = 1/2, by Newton on
   20 terms (tail bound at tau = 0.063 below 1e-100) from tau = 0.063. */
CD_FN double cd_cylinder_half_tau(void) {
    double alpha[20], tau = 0.063;
    int it, n;
    cd_bessel_j0_zeros(20, alpha);
    for (it = 0; it < 20; ++it) {
        double f = 0, rate = 0, step;
        for (n = 19; n >= 0; --n) {
            double e = exp(-alpha[n] * alpha[n] * tau);
            f += 4 / (alpha[n] * alpha[n]) * e;
            rate += 4 * e;
        }
        step = (1 - f - 0.5) / rate; /* d(loss)/d tau = sum 4 e^{-alpha^2 tau} */
        tau -= step;
        if (fabs(step) < 1e-17 * tau) break;
    }
    return tau;
}

/* ---- Laguerre cells: power diagrams of disks and spheres, conductances from them ----

   WHAT
   The finite-volume reading of the link scheme for ANY packing of disks (2D) or
   spheres (3D), so that D_m holds without calibration. Each particle's cell is its
   Laguerre (power, radical) cell
       V_i = { x in the domain : |x - x_i|^2 - r_i^2 <= |x - x_j|^2 - r_j^2 for all j },
   and the face between i and j lies on the radical plane, perpendicular to the centre
   line, at the signed distances
       h_i = (d^2 + r_i^2 - r_j^2) / (2 d)  from x_i,   h_j = d - h_i  from x_j
   (d = |x_j - x_i|; r = 0 everywhere gives the Voronoi diagram). For touching
   particles the face is their common tangent plane (h_i = r_i); for non-overlapping
   ones it lies outside both, so every cell holds its particle and none is empty. The
   cells tile the domain (the box lo..hi, optionally cut by half-spaces n.x <= b)
   whatever the radii. From them:
       link          g_ij = D_m A_ij / d_ij                      -> cd_links.g
       cell          m_i = V_i (area or volume)                  -> cd_particles.measure
       boundary      k_b = D_m A_b / h_b to the concentration held outside boundary
                     face b (h_b: centre to plane)               -> k_env, c_env
       opened face   D_m A_ij / h_i on i's side and D_m A_ij / h_j on j's side: a crack
                     through the face exposes both cells to the outside
   and the steps above discretise dc/dt = D_m lap c on the cells. (Hexagonal disks:
   A = d/sqrt(3), so g = D_m/sqrt(3): the paper's D_m = sqrt(3) D_p.)

   API, IN THE ORDER A USER CALLS IT
     cd_cells_pairs_work_bytes(n)            scratch bytes for cd_cells_pairs (from n)
     cd_cells_pairs(dim, n, x, y, z, rc, cap, pi, pj, &npairs, work, bytes)
                                             every pair closer than rc (a cell grid,
                                             O(n)); cap too small: CD_ERR_OUTPUT_CAPACITY
                                             and *npairs = the count (cap = 0 counts)
     cd_cells_spec s = cd_default_cells_spec();   dim, n, x, y, z, r, pairs, rc, box,
                                             optional half-spaces, max_vertices, tol
     cd_cells_out o = cd_default_cells_out();     measure, face (+ h_i, h_j, centroids),
                                             the boundary-face list bf_* (capacity bf_cap)
     cd_cells_work_bytes(&s, &o)             scratch bytes for cd_cells_compute and
                                             cd_cells_cell (0: invalid counts)
     cd_cells_compute(&s, &o, work, bytes, &where)   every cell, face and boundary
                                             face; o.n_bfaces, o.stats
     cd_cells_cell(&s, i, faces, cap, &nfaces, &measure, work, bytes, &where)
                                             one cell with each face's owner, measure,
                                             h, normal and centroid (tests, output)
     cd_cells_links(&s, &o, D_m, g)          g_ij = D_m A_ij / d_ij for every pair
     cd_cells_boundary(&s, &o, D_m, plane_c, k_env, c_env, &where)
                                             held / outside boundary faces -> k_env, c_env
     cd_cells_opening(&s, &o, k, D_m, &k_i, &k_j)   the two sides of opened face k
     cd_sphere_loss(tau, tol), cd_sphere_loss_terms(tau, N), cd_sphere_loss_tail(tau, N),
     cd_sphere_loss_short(tau, N), cd_sphere_loss_short_tail(tau, N),
     cd_sphere_profile(rho, tau, C0, C1, N), cd_sphere_half_tau()  (Crank 6.18-6.21,
                                             the sphere section below)
   Boundary planes are numbered 0 .. 2 dim - 1 for the box (x >= lo[0], x <= hi[0],
   y >= lo[1], y <= hi[1], z >= lo[2], z <= hi[2]: voro++'s walls -1 .. -6) and
   2 dim + q for the caller's half-space q. A cell has at most one face on each plane,
   so bf_cap = n (2 dim + nplanes) always suffices (cd_cells_compute returns the exact
   count in o.n_bfaces; boundary faces come out ordered by particle). Every output is a
   pure output, written only when the call returns CD_OK (values are staged in the
   work block): a failed call leaves the caller's arrays as they were. Inputs are read
   as cd_real and computed in double. Single-threaded; the cells are independent, so a
   host may split the particles (one work block per thread; the face means need both
   sides). No periodic boundaries (a host can add image particles).

   EXAMPLE (n disks x, y, r in the box [0, 40] x [0, 20], largest radius rmax, D_m = 1;
   error checks left out)
     int np = 0, *pi, *pj;
     long where;
     double rc = 6 * rmax;
     size_t pb = cd_cells_pairs_work_bytes(n), wb;
     void *pw = malloc(pb), *w;
     cd_cells_spec s = cd_default_cells_spec();
     cd_cells_out o = cd_default_cells_out();
     cd_cells_pairs(2, n, x, y, NULL, rc, 0, NULL, NULL, &np, pw, pb);   // counts them
     pi = malloc(sizeof(int) * np);
     pj = malloc(sizeof(int) * np);
     cd_cells_pairs(2, n, x, y, NULL, rc, np, pi, pj, &np, pw, pb);
     s.dim = 2; s.n = n; s.x = x; s.y = y; s.r = r;
     s.npairs = np; s.pi = pi; s.pj = pj; s.rc = rc;
     s.hi[0] = 40; s.hi[1] = 20;
     o.measure = malloc(sizeof(cd_real) * n);
     o.face = malloc(sizeof(cd_real) * np);
     o.bf_cap = 4 * n;
     o.bf_particle = malloc(sizeof(int) * o.bf_cap);
     o.bf_plane = malloc(sizeof(int) * o.bf_cap);
     o.bf_face = malloc(sizeof(cd_real) * o.bf_cap);
     o.bf_h = malloc(sizeof(cd_real) * o.bf_cap);
     wb = cd_cells_work_bytes(&s, &o);
     w = malloc(wb);
     if (cd_cells_compute(&s, &o, w, wb, &where) == CD_OK) {
         cd_real *g = malloc(sizeof(cd_real) * np);
         cd_cells_links(&s, &o, 1.0, g);     // for cd_links.g; o.measure for cd_particles
     }
   CD_ERR_CELL_INCOMPLETE asks for a larger rc; a successful run's stats.rc_needed says
   the rc with which the ball test below alone proves every cell.

   COMPLETENESS (Voro++'s rule, generalised to power distances)
   The caller promises that every pair closer than rc is a candidate; r_max is the
   largest radius. A particle j that is not a candidate of i has d >= rc and
   r_j <= r_max, so its radical plane lies at
       h_i = (d^2 + r_i^2 - r_j^2) / (2d) >= f(d) = d/2 + (r_i^2 - r_max^2) / (2d)
   from x_i, and f'(d) = 1/2 + (r_max^2 - r_i^2) / (2 d^2) > 0, so
       h_i >= f(rc) = (rc^2 - r_max^2 + r_i^2) / (2 rc) = R_i.
   A convex cell whose vertices all satisfy |v - x_i| <= R_i lies in the ball of
   radius R_i about x_i, which the half-space { u . e <= h_i } of j contains: no
   particle outside the list cuts the cell, and the cell clipped by the candidates is
   the true one. For equal radii R_i = rc/2 (Voro++'s "half the candidate radius").
   Per vertex, the same argument reads: j cuts the cell at vertex v only if
   |v - x_j|^2 < |v - x_i|^2 - r_i^2 + r_j^2 <= rho_v^2 (rho_v^2 = |v - x_i|^2 - r_i^2
   + r_max^2; it is enough to test the vertices, since an open half-space meets a
   convex polytope only if it holds a vertex), so v is safe when no centre at distance
   >= rc from x_i lies in the ball B(v, rho_v); |v - x_i| <= R_i is the case
   B(v, rho_v) inside B(x_i, rc). Every particle is known, so its centre lies in the
   box of all centres: a vertex is also safe when the cube about B(v, rho_v), clipped
   to that box, lies inside B(x_i, rc). This second test proves the cells at the
   corners and edges of a sample (which reach far from their centres) without a
   larger rc. A cell is proven when every vertex is safe and none of its faces is
   artificial (below); otherwise CD_ERR_CELL_INCOMPLETE with where = i. A cell that is
   empty from the candidates is proven empty (more cuts keep it empty); a particle
   listed with all n - 1 others (or rc = HUGE_VAL) is proven whatever its size.

   ALGORITHM, PER CELL (O(k + c V) for k candidates, c cuts, V vertices; O(n) overall)
   The pairs are grouped per particle in the work block (with a duplicate check), and
   the particles are visited in the order of a grid of about n cells over the box, so
   that cells built one after another share their neighbours' data in cache whatever
   the order of the caller's arrays. Cell i starts as the box [lo, hi] cut down to the
   cube of half-width rc (1 + 1e-6) about x_i (its surplus faces are artificial: a
   proven cell never keeps one), in coordinates relative to x_i (round-off ~ eps |v|,
   not eps |x|). The candidates' radical planes are applied nearest first (a min-heap
   on h |h|, built first from the planes within 2.5 x the nearest, then, only if the
   cell still reaches beyond that, from the rest) and the loop stops at the first
   plane with h >= max |v| (no later plane can cut); then the caller's half-spaces that
   can reach the cell. 2D: the convex polygon is clipped (Sutherland-Hodgman) keeping
   the owner (pair k, or boundary plane -1 - p) of each edge. 3D: the convex
   polyhedron is a list of faces, each a vertex loop with an owner; each vertex is
   classified once per cut, each cut edge gets one new vertex shared by its two faces,
   every cut face leaves a segment on the plane, and the segments are chained into
   the new face. Volume and face areas from the polygons (fan triangles: the
   divergence theorem), centroids area-weighted. Each face is computed from both of
   its cells and the output is their mean.

   ROBUSTNESS
   A vertex within tol |a| max|v| of a plane (tol = cd_cells_spec.tol, default 1e-12,
   relative to the cell's size) counts as on it: it is kept, the plane adds no face
   through it, and a plane that only touches the cell changes nothing. So the lattice
   degeneracies (four squares or eight cubes meeting at a vertex, FCC's 4-valent
   vertices) give exact zero faces to the diagonal neighbours, not 1e-16 slivers
   (tests/test_cells.c checks == 0). The topology stays consistent because each
   vertex has one classification per cut. Where it is not robust: planes that cross
   within tol of each other inside a cell (a face thinner than tol x the cell size may
   come out as a sliver of that size or vanish; the neighbouring measures are off by
   as much), and a segment chain that does not close (only possible for such
   near-coincident planes) returns CD_ERR_CELL_DEGENERATE. Two identical planes (a
   radical plane equal to a boundary plane, or two neighbours sharing one plane) give
   the face to the one applied first and 0 to the other. o.stats.max_mismatch is the
   largest |A from i - A from j| / d^(dim-1): 1e-15 .. 7e-14 measured on random sets
   (the larger values for overlapping particles at small d). Coincident centres: the
   smaller particle's cell is empty; equal radii there are CD_ERR_COINCIDENT. An empty
   cell (a small particle swallowed by overlapping neighbours) has measure 0: leave it
   out of the diffusion system (cd_check refuses a zero measure). Centres outside the
   domain are allowed (their h_b is negative; cd_cells_boundary refuses to hold such a
   face, CD_ERR_FACE_BEHIND); so is a face behind its centre (h_i < 0, strongly
   overlapping particles), which cd_cells_opening refuses to open.

   WHY A LINEAR FIELD IS AN EXACT STEADY STATE
   Take c(x) = c_0 + G.x. Along a link c_j - c_i = G.(x_j - x_i) = d_ij G.n_ij with n_ij
   the face's unit normal, because the face is perpendicular to the centre line. So
       sum_j g_ij (c_j - c_i) = D_m sum_j (A_ij / d_ij) d_ij G.n_ij = D_m G . sum_f A_f n_f,
   and sum_f A_f n_f = 0 over the faces of any closed polytope (the divergence theorem
   for a constant field): an interior cell is in balance exactly, for any radii and any
   packing. A boundary face held at the field's value on its plane, c_b = c_i + G.n_b h_b
   (the plane is an isoline when G is along n_b), passes D_m (A_b / h_b) G.n_b h_b =
   D_m A_b G.n_b, the same term of the same sum, and a sealed face (no conductance) is
   one with G.n_b = 0: boundary cells balance too. So the linear field is the discrete
   steady state of a slab held at two planes with sealed sides.
   THE FLUX THROUGH ANY CROSS-SECTION. Let S be the cells on one side of a cut (say the
   centres with x < x_0, far enough from the held planes that S holds every cell of the
   low plane and none of the high one). The links leaving S carry
   sum g_ij (c_i - c_j) = -D_m G . sum_{faces between S and the rest} A_f n_f, and since
   the faces of the union of S sum to zero, that is D_m G . (A_low e_x + sum of its
   side-wall faces), whose side normals are perpendicular to e_x: the flux is exactly
   D_m G_x A_section, the width (2D) or area (3D) of the section, for any packing. The
   steady-flux measurement of D_m is therefore exact to round-off; only the transient
   (the half time, through the cell measures) carries a discretisation error.
   For a centrally symmetric lattice the second identity, sum_f A_f n_f (x_f - x_i)^T
   = V I with x_f - x_i = (d_f/2) n_f, gives the scheme's effective diffusivity
       (1/2V) sum_j g_j d_j^2 n_j n_j^T = (D_m / V) sum_f A_f (d_f/2) n_f n_f^T = D_m I.
   LATTICES (nearest-neighbour distance d; the checks of tests/test_cells.c):
     hexagonal disks   A = d/sqrt(3), V = (sqrt(3)/2) d^2: g = D_m/sqrt(3), so the
                       paper's uniform D_p = D_m/sqrt(3), D_m = sqrt(3) D_p;
     square disks      A = d, V = d^2: g = D_m (D_m = D_p); the diagonal neighbours
                       touch at a vertex: A = 0;
     simple cubic      A = d^2, V = d^3: g = D_m d (D_m = D_p / d); the edge and corner
                       neighbours touch along an edge or at a vertex: A = 0;
     FCC               12 rhombi of A = d^2/(2 sqrt 2), V = d^3/sqrt 2 (rhombic
                       dodecahedron): g = D_m d/(2 sqrt 2), D_m = 2 sqrt(2) D_p / d; the
                       6 second neighbours touch at the 4-valent vertices: A = 0;
     BCC (cube a)      8 hexagons A_1 = 3 sqrt(3) a^2/16 at d_1 = sqrt(3) a/2 and
                       6 squares A_2 = a^2/8 at d_2 = a, V = a^3/2 (truncated
                       octahedron): g_1 = 3 a D_m/8, g_2 = a D_m/8. Both shells are
                       needed: (8 g_1 d_1^2/3 + 2 g_2 d_2^2)/(2V) = (3/4 + 1/4) D_m; a
                       uniform D_p on the first shell alone gives D_m = sqrt(3) D_p/d_1
                       with the cell V, and the second shell's quarter is missing.

   ACCURACY (measured, tests/test_cells.c and bench/peers/voro_cells.sh)
     lattices: measures, faces, h and (1/2V) sum g d^2 n n^T - D_m I within 1.3e-15
       relative; the faces beyond the shells exactly 0;
     random sets (2D 1:4, 3D 1:2 non-overlapping; overlapping 2D and 3D with empty
       cells and cut corners): |sum A n| / sum A <= 4.3e-16, |sum A n (x_f - x_i)^T -
       V I| / sum A |x_f - x_i| <= 7.3e-15, tiling <= 5.7e-16 relative;
     brute force: measures within 3.3 sigma of point sampling (4e6 / 3e6 points, rms z
       0.98 / 0.85), 2D faces within 7.2e-15 of the exact radical-line intersection,
       3D faces within 2.6 sigma of sampling their plane;
     the linear steady state: residual <= 1.5e-14 of the flux scale, the flux through
       the held plane and through sections within 7.1e-16 of D_m G A;
     voro++ 0.4.6 -r: volumes and face areas equal to its 6 printed digits (2000
       spheres, 3000 disks in a slab, radius ratios 1:2 and 1:4);
     float builds (tests/test_cells_float.c): closed forms within 6.1e-7, the steady
       residual 5.9e-8 of the flux scale.
   COST (bench/bench_cells.c: one core of a shared 2-vCPU VM, gcc -O2, best of three,
   process CPU time; random sequential addition at packing fraction 0.45 / 0.30, radius
   ratio 1:2, the particles in random order; rc grown until every cell is proven, which
   the sample's largest hole sets: 7 r_max for 1e4 and 1e5 disks, 7.7 for 1e6; 6.5 for
   1e3 and 1e4 spheres, 7.15 for 1e5):
     disks     pairs 0.61 / 0.62 / 0.78 us, cells 1.8 / 2.3 / 4.0 us per disk (1e4 / 1e5
               / 1e6; 18 to 22 pairs per disk);
     spheres   pairs 3.2 / 3.2 / 4.9 us, cells 16 / 20 / 22 us per sphere (1e3 / 1e4 /
               1e5; 63 to 109 pairs per sphere, ~14 real cuts of ~2300 cycles each per
               cell); voro++ takes about the same on 2000 spheres (its file output
               included; bench/peers/voro_cells.sh).
   The rise with n is the larger rc (candidates grow as rc^dim) and, at 1e6 disks, the
   1.2 GB work block; at a fixed rc and for particles stored in spatial order the cost
   is flat (1.9 / 2.1 us per disk at 1e4 / 1e5). Work block (cd_cells_work_bytes):
   48 bytes per pair (the pairs grouped per particle, one cell's candidates, the faces
   staged from both sides; 16 dim more with face centroids), 24 per particle, 16 per
   entry of bf_cap (8 dim more with centroids), and 270 kB for the cell itself at the
   default max_vertices = 1024.
*/

/* ---- types ------------------------------------------------------------------ */

typedef struct cd_cells_spec {
    int dim;                  /* 2 (disks) or 3 (spheres); default 2 */
    int n;                    /* particles, >= 0 */
    const cd_real *x, *y, *z; /* centres; z only for dim 3 */
    const cd_real *r;         /* radii >= 0; NULL: all 0 (the Voronoi diagram) */
    int npairs;               /* candidate pairs (i, j), i != j, no pair twice */
    const int *pi, *pj;
    double rc;                /* promise: every pair closer than rc is a candidate;
                                 HUGE_VAL: every pair is (default HUGE_VAL) */
    double lo[3], hi[3];      /* the domain's box (default [0, 1]^dim) */
    int nplanes;              /* extra half-spaces n.x <= b cutting the box */
    const double *planes;     /* nplanes x (dim + 1): n_x, n_y, (n_z,) b */
    int max_vertices;         /* per cell (default 1024); faces <= 2 max_vertices + 8 */
    double tol;               /* relative "on the plane" tolerance (default 1e-12) */
} cd_cells_spec;

typedef struct cd_cells_stats {
    int max_vertices, max_faces; /* the largest counts of any cell */
    int n_empty;              /* cells of measure 0 */
    double max_mismatch;      /* largest |A_ij from i - A_ij from j| / d_ij^(dim-1) */
    double total_measure;     /* sum of the cell measures (= the domain's, to round-off) */
    double rc_needed;         /* the smallest rc with which the ball test alone proves every
                                 cell found: max_i R + sqrt(R^2 + r_max^2 - r_i^2),
                                 R = max |v - x_i| (the box test may need less) */
} cd_cells_stats;

typedef struct cd_cells_out {
    cd_real *measure;         /* [n] cell area (2D) or volume (3D) */
    cd_real *face;            /* [npairs] face length (2D) or area (3D); 0: not touching */
    cd_real *h_i, *h_j;       /* [npairs] optional: signed distances of the face plane
                                 from x_i, x_j (h_i + h_j = d_ij); 0 for coincident */
    cd_real *face_centroid;   /* [dim npairs] optional: x, y(, z) of each face's centroid
                                 (of the face's plane on the centre line when A = 0) */
    int bf_cap;               /* entries of the boundary-face arrays */
    int *bf_particle, *bf_plane; /* [bf_cap] the cell and plane (0..2 dim + nplanes - 1) */
    cd_real *bf_face, *bf_h;  /* [bf_cap] face measure, signed distance centre -> plane */
    cd_real *bf_centroid;     /* [dim bf_cap] optional */
    int n_bfaces;             /* written: boundary faces found (also when > bf_cap) */
    cd_cells_stats stats;     /* written on success */
} cd_cells_out;

/* One face of one cell (cd_cells_cell). */
typedef struct cd_cells_face {
    int owner;                /* pair index k >= 0, or -1 - p for boundary plane p */
    double measure;           /* length (2D) or area (3D) */
    double h;                 /* signed distance from the centre to the face's plane */
    double normal[3];         /* unit outward normal */
    double centroid[3];       /* absolute coordinates */
} cd_cells_face;

#define CD__CELLS_PI 3.14159265358979323846
#define CD__CELLS_ART (-1073741824) /* owner of a start box's artificial faces */
#define CD__CELLS_MAX_PLANES 1000000

CD_FN cd_cells_spec cd_default_cells_spec(void) {
    cd_cells_spec s;
    memset(&s, 0, sizeof s);
    s.dim = 2;
    s.rc = HUGE_VAL;
    s.hi[0] = s.hi[1] = s.hi[2] = 1;
    s.max_vertices = 1024;
    s.tol = 1e-12;
    return s;
}

CD_FN cd_cells_out cd_default_cells_out(void) {
    cd_cells_out o;
    memset(&o, 0, sizeof o);
    return o;
}

/* ---- internals: numbers, work layout ----------------------------------------- */

CD_FN int cd__cells_finite(double v) { return v == v && v - v == 0; }

CD_FN size_t cd__cells_align(size_t off) { return (off + 63) & ~(size_t)63; }

/* Reserves count elements of size sz at the next 64-byte boundary of *off; 0 on overflow. */
CD_FN int cd__cells_take(size_t *off, size_t count, size_t sz, size_t *at) {
    size_t a = cd__cells_align(*off);
    if (a < *off || (sz && count > ((size_t)-1 - a) / sz)) return 0;
    *at = a;
    *off = a + count * sz;
    return 1;
}

/* Offsets of every array in the work block of cd_cells_compute / cd_cells_cell. */
typedef struct cd__cells_lay {
    size_t v, v2, sd, cls, eo, eo2, fs, fl, fo, fs2, fl2, fo2, loop, loop2, map, ekey, seg;
    size_t cfo, cfm, cfc;                  /* the built cell's faces: owner, measure, centroid */
    size_t nbi, nbj, nbk, start, adj, adjn, stamp; /* candidates of one cell; pairs grouped per particle */
    size_t ord, gcnt;                      /* the order cd_cells_compute visits the particles in */
    size_t sm, slo, shi, sclo, schi;       /* staged measure; face from each side (+ moments) */
    size_t sbp, sbq, sba, sbc;             /* staged boundary faces */
    size_t total;
    int mv, mf, ml;
} cd__cells_lay;

CD_FN int cd__cells_layout(const cd_cells_spec *s, const cd_cells_out *o, cd__cells_lay *L) {
    size_t off = 0, n, np, nb, dim, mv, mf, ml;
    int ok = 1;
    if (!s || s->n < 0 || s->npairs < 0 || (s->dim != 2 && s->dim != 3) || s->max_vertices < 1 ||
        s->max_vertices > (1 << 24) || (o && o->bf_cap < 0))
        return 0;
    n = (size_t)s->n;
    np = (size_t)s->npairs;
    nb = o ? (size_t)o->bf_cap : 0;
    dim = (size_t)s->dim;
    mv = (size_t)s->max_vertices;
    mf = 2 * mv + 8;
    ml = 6 * mv + 16;
    L->mv = (int)mv;
    L->mf = (int)mf;
    L->ml = (int)ml;
    ok = ok && cd__cells_take(&off, 3 * mv, sizeof(double), &L->v);
    ok = ok && cd__cells_take(&off, 3 * mv, sizeof(double), &L->v2);
    ok = ok && cd__cells_take(&off, mv, sizeof(double), &L->sd);
    ok = ok && cd__cells_take(&off, mv, sizeof(int), &L->cls);
    ok = ok && cd__cells_take(&off, mv, sizeof(int), &L->eo);
    ok = ok && cd__cells_take(&off, mv, sizeof(int), &L->eo2);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fs);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fl);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fo);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fs2);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fl2);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->fo2);
    ok = ok && cd__cells_take(&off, ml, sizeof(int), &L->loop);
    ok = ok && cd__cells_take(&off, ml, sizeof(int), &L->loop2);
    ok = ok && cd__cells_take(&off, mv, sizeof(int), &L->map);
    ok = ok && cd__cells_take(&off, 3 * mv, sizeof(int), &L->ekey);
    ok = ok && cd__cells_take(&off, 2 * mf, sizeof(int), &L->seg);
    ok = ok && cd__cells_take(&off, mf, sizeof(int), &L->cfo);
    ok = ok && cd__cells_take(&off, mf, sizeof(double), &L->cfm);
    ok = ok && cd__cells_take(&off, 3 * mf, sizeof(double), &L->cfc);
    ok = ok && cd__cells_take(&off, np + 1, sizeof(int), &L->nbi);
    ok = ok && cd__cells_take(&off, np + 1, sizeof(int), &L->nbj);
    ok = ok && cd__cells_take(&off, np + 1, sizeof(double), &L->nbk);
    ok = ok && cd__cells_take(&off, n + 1, sizeof(int), &L->start);
    ok = ok && np <= ((size_t)-1) / 2 && cd__cells_take(&off, 2 * np + 1, sizeof(int), &L->adj);
    ok = ok && cd__cells_take(&off, 2 * np + 1, sizeof(int), &L->adjn);
    ok = ok && cd__cells_take(&off, n + 1, sizeof(int), &L->stamp);
    ok = ok && cd__cells_take(&off, n + 1, sizeof(int), &L->ord);
    ok = ok && cd__cells_take(&off, n + 2, sizeof(int), &L->gcnt);
    ok = ok && cd__cells_take(&off, n + 1, sizeof(double), &L->sm);
    ok = ok && cd__cells_take(&off, np + 1, sizeof(double), &L->slo);
    ok = ok && cd__cells_take(&off, np + 1, sizeof(double), &L->shi);
    if (o && o->face_centroid) {
        ok = ok && np <= ((size_t)-1) / 4 && cd__cells_take(&off, dim * np + 1, sizeof(double), &L->sclo);
        ok = ok && cd__cells_take(&off, dim * np + 1, sizeof(double), &L->schi);
    } else
        L->sclo = L->schi = 0;
    ok = ok && cd__cells_take(&off, nb + 1, sizeof(int), &L->sbp);
    ok = ok && cd__cells_take(&off, nb + 1, sizeof(int), &L->sbq);
    ok = ok && cd__cells_take(&off, nb + 1, sizeof(double), &L->sba);
    if (o && o->bf_centroid)
        ok = ok && nb <= ((size_t)-1) / 4 && cd__cells_take(&off, dim * nb + 1, sizeof(double), &L->sbc);
    else
        L->sbc = 0;
    L->total = cd__cells_align(off);
    return ok && L->total >= off;
}

/* Bytes of scratch that cd_cells_compute and cd_cells_cell need for s and o (o may be
   NULL for cd_cells_cell alone); 0 when the counts are invalid or the size overflows. */
CD_FN size_t cd_cells_work_bytes(const cd_cells_spec *s, const cd_cells_out *o) {
    cd__cells_lay L;
    return cd__cells_layout(s, o, &L) ? L.total : 0;
}

/* ---- internals: one convex cell ------------------------------------------------- */

typedef struct cd__cells_poly {
    int dim, mv, mf, ml;      /* capacities: vertices, faces, loop entries */
    int nv, nf, nl;           /* vertices; faces and loop entries (3D) */
    double *v, *v2;           /* vertices relative to the centre (dim each); 2D: two buffers */
    double *sd;               /* signed distance of each vertex to the cutting plane */
    int *cls;                 /* -1 inside, 0 on, +1 outside the cutting plane */
    int *eo, *eo2;            /* 2D: owner of the edge from vertex k to k + 1 */
    int *fs, *fl, *fo, *loop; /* 3D faces: loop start, length, owner; loop entries */
    int *fs2, *fl2, *fo2, *loop2;
    int *map, *ekey, *seg;    /* 3D scratch: vertex renumbering, cut edges, segments */
    double r2;                /* largest |v|^2 */
    double tol;               /* relative tolerance */
} cd__cells_poly;

CD_FN void cd__cells_update_r2(cd__cells_poly *P) {
    double m = 0;
    int k, d = P->dim;
    for (k = 0; k < P->nv; ++k) {
        const double *v = P->v + d * k;
        double q = v[0] * v[0] + v[1] * v[1] + (d == 3 ? v[2] * v[2] : 0.0);
        if (q > m) m = q;
    }
    P->r2 = m;
}

/* The start cell: the box lo..hi (relative to the centre), each face's owner given
   (-x, +x, -y, +y, -z, +z). */
CD_FN void cd__cells_box(cd__cells_poly *P, const double lo[3], const double hi[3], const int own[6]) {
    int k;
    if (P->dim == 2) {
        static const int bx[4] = {0, 1, 1, 0}, by[4] = {0, 0, 1, 1};
        for (k = 0; k < 4; ++k) {
            P->v[2 * k] = bx[k] ? hi[0] : lo[0];
            P->v[2 * k + 1] = by[k] ? hi[1] : lo[1];
        }
        P->eo[0] = own[2]; /* bottom: y = lo */
        P->eo[1] = own[1]; /* right */
        P->eo[2] = own[3]; /* top */
        P->eo[3] = own[0]; /* left */
        P->nv = 4;
    } else {
        /* vertex k has x = bit 0, y = bit 1, z = bit 2; loops counter-clockwise seen from outside */
        static const int f[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                    {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
        int j;
        for (k = 0; k < 8; ++k) {
            P->v[3 * k] = (k & 1) ? hi[0] : lo[0];
            P->v[3 * k + 1] = (k & 2) ? hi[1] : lo[1];
            P->v[3 * k + 2] = (k & 4) ? hi[2] : lo[2];
        }
        for (j = 0; j < 6; ++j) {
            P->fs[j] = 4 * j;
            P->fl[j] = 4;
            P->fo[j] = own[j];
            for (k = 0; k < 4; ++k) P->loop[4 * j + k] = f[j][k];
        }
        P->nv = 8;
        P->nf = 6;
        P->nl = 24;
    }
    cd__cells_update_r2(P);
}

/* Classifies the vertices against a.u <= b. Returns 0 (nothing outside: no change),
   1 (nothing inside: the cell is now empty) or 2 (a real cut). */
CD_FN int cd__cells_classify(cd__cells_poly *P, const double *a, double b) {
    int k, d = P->dim, nin = 0, nout = 0;
    double an = sqrt(a[0] * a[0] + a[1] * a[1] + (d == 3 ? a[2] * a[2] : 0.0));
    double tol = P->tol * an * sqrt(P->r2);
    for (k = 0; k < P->nv; ++k) {
        const double *v = P->v + d * k;
        double s = a[0] * v[0] + a[1] * v[1] + (d == 3 ? a[2] * v[2] : 0.0) - b;
        P->sd[k] = s;
        P->cls[k] = s < -tol ? -1 : (s > tol ? 1 : 0);
        nin += s < -tol;
        nout += s > tol;
    }
    if (!nout) return 0;
    if (!nin) return 1;
    return 2;
}

/* The point where edge (p inside, q outside) crosses the plane, into out. */
CD_FN void cd__cells_cross(const cd__cells_poly *P, int p, int q, double *out) {
    int c, d = P->dim;
    double t = P->sd[p] / (P->sd[p] - P->sd[q]);
    for (c = 0; c < d; ++c) out[c] = P->v[d * p + c] + t * (P->v[d * q + c] - P->v[d * p + c]);
}

/* 2D: clips the polygon by a.u <= b; the new edge is owned by owner.
   Returns 0 (unchanged or cut), 1 (empty) or CD_ERR_CELL_CAPACITY. */
CD_FN int cd__cells_cut2(cd__cells_poly *P, const double *a, double b, int owner) {
    int k, m = P->nv, n2 = 0, c = cd__cells_classify(P, a, b);
    double *t;
    int *ti;
    if (c == 0) return 0;
    if (c == 1) {
        P->nv = 0;
        return 1;
    }
    for (k = 0; k < m; ++k) {
        int kn = k + 1 < m ? k + 1 : 0, ck = P->cls[k], cn = P->cls[kn];
        if (ck <= 0) {
            if (n2 >= P->mv) return CD_ERR_CELL_CAPACITY;
            P->v2[2 * n2] = P->v[2 * k];
            P->v2[2 * n2 + 1] = P->v[2 * k + 1];
            P->eo2[n2++] = (ck == 0 && cn > 0) ? owner : P->eo[k];
            if (ck < 0 && cn > 0) { /* leaving: the rest of the way runs along the plane */
                if (n2 >= P->mv) return CD_ERR_CELL_CAPACITY;
                cd__cells_cross(P, k, kn, P->v2 + 2 * n2);
                P->eo2[n2++] = owner;
            }
        } else if (cn < 0) { /* entering: the rest of edge k is kept */
            if (n2 >= P->mv) return CD_ERR_CELL_CAPACITY;
            cd__cells_cross(P, kn, k, P->v2 + 2 * n2);
            P->eo2[n2++] = P->eo[k];
        }
    }
    t = P->v; P->v = P->v2; P->v2 = t;
    ti = P->eo; P->eo = P->eo2; P->eo2 = ti;
    P->nv = n2;
    if (n2 < 3) {
        P->nv = 0;
        return 1;
    }
    cd__cells_update_r2(P);
    return 0;
}

/* 3D: the vertex on edge (p, q), one of them inside and the other outside; made once
   per cut and shared by the edge's two faces. -1 when the vertex capacity is full. */
CD_FN int cd__cells_edge_vertex(cd__cells_poly *P, int p, int q, int *ncut) {
    int lo = p < q ? p : q, hi = p < q ? q : p, k, id;
    for (k = 0; k < *ncut; ++k)
        if (P->ekey[3 * k] == lo && P->ekey[3 * k + 1] == hi) return P->ekey[3 * k + 2];
    if (P->nv >= P->mv || *ncut >= P->mv) return -1;
    id = P->nv++;
    if (P->cls[p] < 0) cd__cells_cross(P, p, q, P->v + 3 * id);
    else cd__cells_cross(P, q, p, P->v + 3 * id);
    P->cls[id] = 0;
    P->ekey[3 * *ncut] = lo;
    P->ekey[3 * *ncut + 1] = hi;
    P->ekey[3 * *ncut + 2] = id;
    ++*ncut;
    return id;
}

/* 3D: one face's loop after the cut, appended to loop2 (and its segments on the
   plane, exit -> entry, to seg). Returns 0 or a status. */
CD_FN int cd__cells_cut_face(cd__cells_poly *P, int f, int *nl2, int *nf2, int *ncut, int *nseg) {
    const int *L = P->loop + P->fs[f];
    int m = P->fl[f], k0, k, start2 = *nl2, exitv = -1, nout = 0, a, ia, ib;
    for (k = 0; k < m; ++k) nout += P->cls[L[k]] > 0;
    if (nout == 0) { /* untouched: copied */
        if (*nl2 + m > P->ml || *nf2 >= P->mf) return CD_ERR_CELL_CAPACITY;
        memcpy(P->loop2 + *nl2, L, sizeof(int) * (size_t)m);
        P->fs2[*nf2] = *nl2;
        P->fl2[*nf2] = m;
        P->fo2[*nf2] = P->fo[f];
        ++*nf2;
        *nl2 += m;
        return 0;
    }
    if (nout == m) return 0; /* wholly outside: the face goes */
    for (k0 = 0; P->cls[L[k0]] > 0; ++k0) {}
    for (k = 0, ia = k0; k < m; ++k, ia = ib) { /* from a kept vertex, once round */
        int b, ca, cb;
        ib = ia + 1 < m ? ia + 1 : 0;
        a = L[ia];
        b = L[ib];
        ca = P->cls[a];
        cb = P->cls[b];
        if (ca <= 0) {
            if (*nl2 >= P->ml) return CD_ERR_CELL_CAPACITY;
            P->loop2[(*nl2)++] = a;
            if (cb > 0) { /* leaving */
                exitv = a;
                if (ca < 0) {
                    exitv = cd__cells_edge_vertex(P, a, b, ncut);
                    if (exitv < 0 || *nl2 >= P->ml) return CD_ERR_CELL_CAPACITY;
                    P->loop2[(*nl2)++] = exitv;
                }
            }
        } else if (cb <= 0) { /* entering: at a new vertex, or at b if b is on the plane */
            int entry = b;
            if (cb < 0) {
                entry = cd__cells_edge_vertex(P, a, b, ncut);
                if (entry < 0 || *nl2 >= P->ml) return CD_ERR_CELL_CAPACITY;
                P->loop2[(*nl2)++] = entry;
            }
            if (exitv < 0) return CD_ERR_CELL_DEGENERATE;
            if (exitv != entry) {
                if (*nseg >= P->mf) return CD_ERR_CELL_CAPACITY;
                P->seg[2 * *nseg] = exitv;
                P->seg[2 * *nseg + 1] = entry;
                ++*nseg;
            }
            exitv = -1;
        }
    }
    if (*nl2 - start2 >= 3) {
        if (*nf2 >= P->mf) return CD_ERR_CELL_CAPACITY;
        P->fs2[*nf2] = start2;
        P->fl2[*nf2] = *nl2 - start2;
        P->fo2[*nf2] = P->fo[f];
        ++*nf2;
    } else
        *nl2 = start2; /* two vertices or fewer: no area */
    return 0;
}

/* 3D: chains the segments into the new face (each segment exit -> entry of a face
   is traversed entry -> exit by the new face, whose normal is the plane's). */
CD_FN int cd__cells_new_face(cd__cells_poly *P, int nseg, int owner, int *nl2, int *nf2) {
    int start2 = *nl2, first, cur, used = 1, t;
    if (nseg < 3) return CD_ERR_CELL_DEGENERATE;
    if (*nf2 >= P->mf || *nl2 + nseg > P->ml) return CD_ERR_CELL_CAPACITY;
    first = P->seg[1];
    P->loop2[(*nl2)++] = first;
    cur = P->seg[0];
    P->seg[1] = -2; /* mark segment 0 used */
    while (cur != first) {
        int found = -1;
        if (*nl2 >= P->ml) return CD_ERR_CELL_CAPACITY;
        P->loop2[(*nl2)++] = cur;
        for (t = 1; t < nseg; ++t)
            if (P->seg[2 * t + 1] == cur) {
                if (found >= 0) return CD_ERR_CELL_DEGENERATE;
                found = t;
            }
        if (found < 0) return CD_ERR_CELL_DEGENERATE;
        cur = P->seg[2 * found];
        P->seg[2 * found + 1] = -2;
        ++used;
    }
    if (used != nseg) return CD_ERR_CELL_DEGENERATE; /* more than one loop */
    P->fs2[*nf2] = start2;
    P->fl2[*nf2] = *nl2 - start2;
    P->fo2[*nf2] = owner;
    ++*nf2;
    return 0;
}

/* 3D: clips the polyhedron by a.u <= b, the new face owned by owner.
   Returns 0, 1 (empty) or a status. */
CD_FN int cd__cells_cut3(cd__cells_poly *P, const double *a, double b, int owner) {
    int c = cd__cells_classify(P, a, b), f, k, st, nl2 = 0, nf2 = 0, ncut = 0, nseg = 0, nv2 = 0;
    int *ti;
    if (c == 0) return 0;
    if (c == 1) {
        P->nv = P->nf = P->nl = 0;
        return 1;
    }
    for (f = 0; f < P->nf; ++f)
        if ((st = cd__cells_cut_face(P, f, &nl2, &nf2, &ncut, &nseg)) != 0) return st;
    if ((st = cd__cells_new_face(P, nseg, owner, &nl2, &nf2)) != 0) return st;
    /* keep the vertices the new loops use, in order (map[k] <= k: compaction in place) */
    for (k = 0; k < P->nv; ++k) P->map[k] = -1;
    for (k = 0; k < nl2; ++k) P->map[P->loop2[k]] = 1;
    for (k = 0; k < P->nv; ++k)
        if (P->map[k] >= 0) {
            P->map[k] = nv2;
            P->v[3 * nv2] = P->v[3 * k];
            P->v[3 * nv2 + 1] = P->v[3 * k + 1];
            P->v[3 * nv2 + 2] = P->v[3 * k + 2];
            ++nv2;
        }
    for (k = 0; k < nl2; ++k) P->loop2[k] = P->map[P->loop2[k]];
    ti = P->fs; P->fs = P->fs2; P->fs2 = ti;
    ti = P->fl; P->fl = P->fl2; P->fl2 = ti;
    ti = P->fo; P->fo = P->fo2; P->fo2 = ti;
    ti = P->loop; P->loop = P->loop2; P->loop2 = ti;
    P->nv = nv2;
    P->nf = nf2;
    P->nl = nl2;
    if (nf2 < 4 || nv2 < 4) {
        P->nv = P->nf = P->nl = 0;
        return 1;
    }
    cd__cells_update_r2(P);
    return 0;
}

CD_FN int cd__cells_cut(cd__cells_poly *P, const double *a, double b, int owner) {
    return P->dim == 2 ? cd__cells_cut2(P, a, b, owner) : cd__cells_cut3(P, a, b, owner);
}

/* ---- internals: building one cell ----------------------------------------------- */

typedef struct cd__cells_ctx {
    const cd_cells_spec *s;
    double rmax2;             /* the largest r^2 */
    cd__cells_poly P;
    int *nbi, *nbj;           /* candidate pairs of the current cell, their neighbours ... */
    double *nbk;              /* ... and the distance of each one's plane */
    int *cfo, ncf;            /* the built cell's faces: owner, */
    double *cfm, *cfc;        /* measure, centroid (relative to the centre) */
    double measure, R2, Rb;   /* cell measure, max |v|^2, the completeness radius */
    double bblo[3], bbhi[3];  /* the bounding box of every centre */
    int empty;
    long bad_pair;            /* the pair of a CD_ERR_COINCIDENT */
} cd__cells_ctx;

CD_FN void cd__cells_pos(const cd_cells_spec *s, int i, double x[3]) {
    x[0] = (double)s->x[i];
    x[1] = (double)s->y[i];
    x[2] = s->dim == 3 ? (double)s->z[i] : 0.0;
}
CD_FN double cd__cells_rad(const cd_cells_spec *s, int i) { return s->r ? (double)s->r[i] : 0.0; }

/* A binary min-heap of the candidates by plane distance (key), with the pair (idx)
   and the neighbour (nbj) of each: the nearest plane comes first, and the planes beyond
   the early stop are never ordered. */
CD_FN void cd__cells_sift(double *key, int *idx, int *nbj, int root, int m) {
    while (2 * root + 1 < m) {
        int c = 2 * root + 1, ti;
        double tk;
        if (c + 1 < m && key[c + 1] < key[c]) ++c;
        if (!(key[c] < key[root])) return;
        tk = key[c]; key[c] = key[root]; key[root] = tk;
        ti = idx[c]; idx[c] = idx[root]; idx[root] = ti;
        ti = nbj[c]; nbj[c] = nbj[root]; nbj[root] = ti;
        root = c;
    }
}
CD_FN void cd__cells_heapify(double *key, int *idx, int *nbj, int m) {
    int k;
    for (k = m / 2 - 1; k >= 0; --k) cd__cells_sift(key, idx, nbj, k, m);
}
CD_FN void cd__cells_pop(double *key, int *idx, int *nbj, int m) {
    key[0] = key[m - 1];
    idx[0] = idx[m - 1];
    nbj[0] = nbj[m - 1];
    cd__cells_sift(key, idx, nbj, 0, m - 1);
}

/* The plane of pair k seen from particle i: a.u <= b with u relative to x_i. */
CD_FN int cd__cells_other(const cd_cells_spec *s, int k, int i) { return s->pi[k] == i ? s->pj[k] : s->pi[k]; }

CD_FN void cd__cells_plane_to(const cd_cells_spec *s, int j, const double xi[3], double ri, double a[3], double *b) {
    double xj[3], rj;
    cd__cells_pos(s, j, xj);
    rj = cd__cells_rad(s, j);
    a[0] = xj[0] - xi[0];
    a[1] = xj[1] - xi[1];
    a[2] = xj[2] - xi[2];
    *b = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + (ri - rj) * (ri + rj)) / 2;
}
CD_FN void cd__cells_pair_plane(const cd_cells_spec *s, int k, int i, const double xi[3], double ri,
                                double a[3], double *b) {
    cd__cells_plane_to(s, cd__cells_other(s, k, i), xi, ri, a, b);
}

/* The half-space q of the caller as a.u <= b about x. */
CD_FN void cd__cells_user_plane(const cd_cells_spec *s, int q, const double x[3], double a[3], double *b) {
    const double *p = s->planes + (size_t)q * (size_t)(s->dim + 1);
    a[0] = p[0];
    a[1] = p[1];
    a[2] = s->dim == 3 ? p[2] : 0.0;
    *b = p[s->dim] - (a[0] * x[0] + a[1] * x[1] + a[2] * x[2]);
}

/* Adds a face piece (owner, measure, centroid relative to the centre) to the cell's
   list, merged with an earlier piece of the same owner (2D tolerance cases). */
CD_FN int cd__cells_add_face(cd__cells_ctx *C, int owner, double m, const double *c) {
    int f, d;
    for (f = 0; f < C->ncf && C->cfo[f] != owner; ++f) {}
    if (f == C->ncf) {
        if (f >= C->P.mf) return CD_ERR_CELL_CAPACITY;
        C->cfo[f] = owner;
        C->cfm[f] = 0;
        C->cfc[3 * f] = C->cfc[3 * f + 1] = C->cfc[3 * f + 2] = 0;
        ++C->ncf;
    }
    for (d = 0; d < 3; ++d) C->cfc[3 * f + d] = (C->cfm[f] * C->cfc[3 * f + d] + m * c[d]) / (C->cfm[f] + m > 0 ? C->cfm[f] + m : 1.0);
    C->cfm[f] += m;
    return 0;
}

/* Measure, faces and centroids of the finished polygon / polyhedron. */
CD_FN int cd__cells_measure(cd__cells_ctx *C) {
    cd__cells_poly *P = &C->P;
    int k, f, st;
    double vol = 0;
    C->ncf = 0;
    if (P->dim == 2) {
        for (k = 0; k < P->nv; ++k) {
            const double *p = P->v + 2 * k, *q = P->v + 2 * (k + 1 < P->nv ? k + 1 : 0);
            double c[3], dx = q[0] - p[0], dy = q[1] - p[1];
            vol += p[0] * q[1] - p[1] * q[0];
            c[0] = (p[0] + q[0]) / 2;
            c[1] = (p[1] + q[1]) / 2;
            c[2] = 0;
            if ((st = cd__cells_add_face(C, P->eo[k], sqrt(dx * dx + dy * dy), c)) != 0) return st;
        }
        C->measure = vol / 2;
        return 0;
    }
    for (f = 0; f < P->nf; ++f) {
        const int *L = P->loop + P->fs[f];
        const double *v0 = P->v + 3 * L[0];
        double S[3] = {0, 0, 0}, M[3] = {0, 0, 0}, a, w = 0, c[3];
        int m = P->fl[f];
        for (k = 1; k + 1 < m; ++k) { /* the fan v0, v_k, v_k+1 */
            const double *p = P->v + 3 * L[k], *q = P->v + 3 * L[k + 1];
            double e1[3], e2[3], t[3];
            e1[0] = p[0] - v0[0]; e1[1] = p[1] - v0[1]; e1[2] = p[2] - v0[2];
            e2[0] = q[0] - v0[0]; e2[1] = q[1] - v0[1]; e2[2] = q[2] - v0[2];
            t[0] = (e1[1] * e2[2] - e1[2] * e2[1]) / 2;
            t[1] = (e1[2] * e2[0] - e1[0] * e2[2]) / 2;
            t[2] = (e1[0] * e2[1] - e1[1] * e2[0]) / 2;
            S[0] += t[0]; S[1] += t[1]; S[2] += t[2];
            vol += v0[0] * (p[1] * q[2] - p[2] * q[1]) + v0[1] * (p[2] * q[0] - p[0] * q[2]) +
                   v0[2] * (p[0] * q[1] - p[1] * q[0]);
        }
        a = sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2]);
        for (k = 1; k + 1 < m && a > 0; ++k) { /* centroid: triangles weighted by their area along S */
            const double *p = P->v + 3 * L[k], *q = P->v + 3 * L[k + 1];
            double e1[3], e2[3], tw;
            e1[0] = p[0] - v0[0]; e1[1] = p[1] - v0[1]; e1[2] = p[2] - v0[2];
            e2[0] = q[0] - v0[0]; e2[1] = q[1] - v0[1]; e2[2] = q[2] - v0[2];
            tw = (S[0] * (e1[1] * e2[2] - e1[2] * e2[1]) + S[1] * (e1[2] * e2[0] - e1[0] * e2[2]) +
                  S[2] * (e1[0] * e2[1] - e1[1] * e2[0])) / (2 * a);
            M[0] += tw * (v0[0] + p[0] + q[0]) / 3;
            M[1] += tw * (v0[1] + p[1] + q[1]) / 3;
            M[2] += tw * (v0[2] + p[2] + q[2]) / 3;
            w += tw;
        }
        c[0] = w > 0 ? M[0] / w : v0[0];
        c[1] = w > 0 ? M[1] / w : v0[1];
        c[2] = w > 0 ? M[2] / w : v0[2];
        if ((st = cd__cells_add_face(C, P->fo[f], a, c)) != 0) return st;
    }
    C->measure = vol / 6;
    return 0;
}

/* Whether no unlisted particle can cut the cell at vertex v (relative to the centre
   x_i): an unlisted j has |x_j - x_i| >= rc and its centre in the box of all centres, and
   it cuts at v only if |v - x_j|^2 < |v - x_i|^2 - r_i^2 + r_j^2 <= rho^2. Proven when
   the ball B(v, rho) lies in B(x_i, rc) (|v| + rho <= rc, i.e. |v| <= R_i), or when the
   cube about that ball, clipped to the box of the centres, lies inside B(x_i, rc). */
CD_FN int cd__cells_vertex_proven(const cd__cells_ctx *C, const double *v, const double xi[3], double ri) {
    const cd_cells_spec *s = C->s;
    double q = v[0] * v[0] + v[1] * v[1] + (s->dim == 3 ? v[2] * v[2] : 0.0), rho, far2 = 0;
    int c;
    if (C->Rb > 0 && q <= C->Rb * C->Rb) return 1;
    rho = sqrt(q - ri * ri + C->rmax2);
    for (c = 0; c < s->dim; ++c) {
        double lo = v[c] - rho, hi = v[c] + rho, blo = C->bblo[c] - xi[c], bhi = C->bbhi[c] - xi[c];
        if (lo < blo) lo = blo;
        if (hi > bhi) hi = bhi;
        if (lo > hi) return 1; /* the ball misses every centre */
        far2 += lo * lo > hi * hi ? lo * lo : hi * hi;
    }
    return far2 < s->rc * s->rc;
}

/* Builds cell i from its ncand candidates (pairs in C->nbi, neighbours in C->nbj).
   Returns CD_OK (C->empty, measure, faces set) or a status. */
CD_FN int cd__cells_build(cd__cells_ctx *C, int i, int ncand) {
    const cd_cells_spec *s = C->s;
    cd__cells_poly *P = &C->P;
    double xi[3], ri = cd__cells_rad(s, i), blo[3], bhi[3], a[3], b, kmin = HUGE_VAL, split;
    int own[6], t, c, q, st, dim = s->dim, m1, stage;
    C->empty = 0;
    C->ncf = 0;
    C->measure = 0;
    C->R2 = 0;
    cd__cells_pos(s, i, xi);
    for (t = 0; t < ncand; ++t) { /* keys h |h| = b |b| / d^2 (h: plane distance); coincident centres */
        int k = C->nbi[t], j = C->nbj[t];
        double rj = cd__cells_rad(s, j), d2;
        cd__cells_plane_to(s, j, xi, ri, a, &b);
        d2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        if (d2 > 0) {
            C->nbk[t] = b * fabs(b) / d2;
            if (C->nbk[t] > 0 && C->nbk[t] < kmin) kmin = C->nbk[t];
        } else if (ri > rj) C->nbk[t] = HUGE_VAL; /* j's cell is empty, i's is not cut */
        else if (ri < rj) C->empty = 1;
        else {
            C->bad_pair = k;
            return CD_ERR_COINCIDENT;
        }
    }
    if (C->empty) return CD_OK;
    if (!(s->rc < HUGE_VAL) || ncand >= s->n - 1) C->Rb = HUGE_VAL;
    else C->Rb = (s->rc - (C->rmax2 - ri * ri) / s->rc) / 2;
    for (c = 0; c < dim; ++c) { /* the start box */
        blo[c] = s->lo[c] - xi[c];
        bhi[c] = s->hi[c] - xi[c];
        own[2 * c] = -1 - 2 * c;
        own[2 * c + 1] = -2 - 2 * c;
        if (C->Rb < HUGE_VAL) {
            double w = s->rc * (1 + 1e-6);
            if (-w > blo[c]) { blo[c] = -w; own[2 * c] = CD__CELLS_ART; }
            if (w < bhi[c]) { bhi[c] = w; own[2 * c + 1] = CD__CELLS_ART; }
        }
        if (!(blo[c] < bhi[c])) {
            C->empty = 1;
            return CD_OK;
        }
    }
    if (dim == 2) { blo[2] = bhi[2] = 0; own[4] = own[5] = CD__CELLS_ART; }
    if (P->mv < (dim == 2 ? 4 : 8)) return CD_ERR_CELL_CAPACITY;
    cd__cells_box(P, blo, bhi, own);
    /* Nearest planes first (a min-heap on h |h|), stopping at the first with h >= max |v|:
       no later plane can cut. In two stages: the planes within 2.5 x the nearest one,
       then, only if the cell still reaches beyond that, the rest. */
    split = kmin < HUGE_VAL ? 6.25 * kmin : HUGE_VAL;
    for (t = m1 = 0; t < ncand; ++t)
        if (C->nbk[t] <= split) {
            double tk = C->nbk[t];
            int ti = C->nbi[t], tj = C->nbj[t];
            C->nbk[t] = C->nbk[m1]; C->nbi[t] = C->nbi[m1]; C->nbj[t] = C->nbj[m1];
            C->nbk[m1] = tk; C->nbi[m1] = ti; C->nbj[m1] = tj;
            ++m1;
        }
    for (stage = 0; stage < 2; ++stage) {
        double *key = C->nbk + (stage ? m1 : 0);
        int *idx = C->nbi + (stage ? m1 : 0), *nbj = C->nbj + (stage ? m1 : 0), m = stage ? ncand - m1 : m1, stop = 0;
        if (stage == 1 && split >= P->r2) break; /* every later plane lies beyond the cell */
        cd__cells_heapify(key, idx, nbj, m);
        for (t = m; t > 0; --t) {
            int k = idx[0];
            if (key[0] >= P->r2) { stop = 1; break; }
            cd__cells_plane_to(s, nbj[0], xi, ri, a, &b);
            cd__cells_pop(key, idx, nbj, t);
            st = cd__cells_cut(P, a, b, k);
            if (st < 0) return st;
            if (st == 1) { C->empty = 1; return CD_OK; }
        }
        if (stop) break;
    }
    for (q = 0; q < s->nplanes; ++q) {
        double an, h;
        cd__cells_user_plane(s, q, xi, a, &b);
        an = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        h = b / an;
        if (h >= 0 && h * h >= P->r2) continue;
        st = cd__cells_cut(P, a, b, -1 - (2 * dim + q));
        if (st < 0) return st;
        if (st == 1) { C->empty = 1; return CD_OK; }
    }
    C->R2 = P->r2;
    if (C->Rb < HUGE_VAL && !(C->Rb > 0 && P->r2 <= C->Rb * C->Rb))
        for (t = 0; t < P->nv; ++t)
            if (!cd__cells_vertex_proven(C, P->v + dim * t, xi, ri)) return CD_ERR_CELL_INCOMPLETE;
    if ((st = cd__cells_measure(C)) != 0) return st;
    for (t = 0; t < C->ncf; ++t)
        if (C->cfo[t] == CD__CELLS_ART && C->cfm[t] > 0) return CD_ERR_CELL_INCOMPLETE;
    if (!(C->measure > 0)) { /* all faces collapsed within the tolerance */
        C->empty = 1;
        C->ncf = 0;
        C->measure = 0;
    }
    return CD_OK;
}

/* ---- internals: validation and the work block ----------------------------------- */

CD_FN int cd__cells_check_spec(const cd_cells_spec *s, long *w) {
    int i, k, c, q, dim;
    *w = -1;
    if (!s || (s->dim != 2 && s->dim != 3) || s->n < 0 || s->npairs < 0 || s->nplanes < 0 ||
        s->nplanes > CD__CELLS_MAX_PLANES || !(s->rc > 0) || !(s->tol >= 0 && s->tol <= 1e-3) ||
        s->max_vertices < 1)
        return CD_ERR_INVALID_ARGUMENT;
    dim = s->dim;
    if (s->n > 0 && (!s->x || !s->y || (dim == 3 && !s->z))) return CD_ERR_INVALID_ARGUMENT;
    if (s->npairs > 0 && (!s->pi || !s->pj)) return CD_ERR_INVALID_ARGUMENT;
    if (s->nplanes > 0 && !s->planes) return CD_ERR_INVALID_ARGUMENT;
    for (c = 0; c < dim; ++c) {
        *w = 2 * c;
        if (!cd__cells_finite(s->lo[c]) || !cd__cells_finite(s->hi[c]) || !(s->lo[c] < s->hi[c]))
            return CD_ERR_BAD_BOUNDARY;
    }
    for (q = 0; q < s->nplanes; ++q) {
        const double *p = s->planes + (size_t)q * (size_t)(dim + 1);
        double nn = 0;
        *w = 2 * dim + q;
        for (c = 0; c <= dim; ++c)
            if (!cd__cells_finite(p[c])) return CD_ERR_BAD_BOUNDARY;
        for (c = 0; c < dim; ++c) nn += p[c] * p[c];
        if (!(nn > 0) || !cd__cells_finite(nn)) return CD_ERR_BAD_BOUNDARY;
    }
    for (i = 0; i < s->n; ++i) {
        double x[3], r = cd__cells_rad(s, i);
        *w = i;
        cd__cells_pos(s, i, x);
        if (!cd__cells_finite(x[0]) || !cd__cells_finite(x[1]) || !cd__cells_finite(x[2]) ||
            !cd__cells_finite(r))
            return CD_ERR_NON_FINITE;
        if (r < 0) return CD_ERR_NEGATIVE_RADIUS;
    }
    for (k = 0; k < s->npairs; ++k) {
        *w = k;
        if (s->pi[k] < 0 || s->pi[k] >= s->n || s->pj[k] < 0 || s->pj[k] >= s->n) return CD_ERR_INDEX_RANGE;
        if (s->pi[k] == s->pj[k]) return CD_ERR_SELF_LINK;
    }
    *w = -1;
    return CD_OK;
}

CD_FN int cd__cells_check_work(const void *work, size_t bytes, size_t need) {
    if (!work || bytes < need) return CD_ERR_WORK_SIZE;
    if ((size_t)work % sizeof(double)) return CD_ERR_INVALID_ARGUMENT;
    return CD_OK;
}

/* Carves the work block into the context and groups the pairs per particle
   (start, adj); finds duplicate pairs. */
CD_FN int cd__cells_setup(const cd_cells_spec *s, const cd__cells_lay *L, void *work, cd__cells_ctx *C,
                          int **start_out, int **adj_out, int **adjn_out, long *w) {
    char *base = (char *)work;
    int *start = (int *)(void *)(base + L->start), *adj = (int *)(void *)(base + L->adj);
    int *adjn = (int *)(void *)(base + L->adjn);
    int *stamp = (int *)(void *)(base + L->stamp);
    int i, k, n = s->n;
    double rmax = 0;
    memset(C, 0, sizeof *C);
    C->s = s;
    C->P.dim = s->dim;
    C->P.mv = L->mv;
    C->P.mf = L->mf;
    C->P.ml = L->ml;
    C->P.tol = s->tol;
    C->P.v = (double *)(void *)(base + L->v);
    C->P.v2 = (double *)(void *)(base + L->v2);
    C->P.sd = (double *)(void *)(base + L->sd);
    C->P.cls = (int *)(void *)(base + L->cls);
    C->P.eo = (int *)(void *)(base + L->eo);
    C->P.eo2 = (int *)(void *)(base + L->eo2);
    C->P.fs = (int *)(void *)(base + L->fs);
    C->P.fl = (int *)(void *)(base + L->fl);
    C->P.fo = (int *)(void *)(base + L->fo);
    C->P.fs2 = (int *)(void *)(base + L->fs2);
    C->P.fl2 = (int *)(void *)(base + L->fl2);
    C->P.fo2 = (int *)(void *)(base + L->fo2);
    C->P.loop = (int *)(void *)(base + L->loop);
    C->P.loop2 = (int *)(void *)(base + L->loop2);
    C->P.map = (int *)(void *)(base + L->map);
    C->P.ekey = (int *)(void *)(base + L->ekey);
    C->P.seg = (int *)(void *)(base + L->seg);
    C->cfo = (int *)(void *)(base + L->cfo);
    C->cfm = (double *)(void *)(base + L->cfm);
    C->cfc = (double *)(void *)(base + L->cfc);
    C->nbi = (int *)(void *)(base + L->nbi);
    C->nbj = (int *)(void *)(base + L->nbj);
    C->nbk = (double *)(void *)(base + L->nbk);
    for (i = 0; i < n; ++i) {
        double r = cd__cells_rad(s, i), x[3];
        int c;
        if (r > rmax) rmax = r;
        cd__cells_pos(s, i, x);
        for (c = 0; c < 3; ++c) {
            if (i == 0 || x[c] < C->bblo[c]) C->bblo[c] = x[c];
            if (i == 0 || x[c] > C->bbhi[c]) C->bbhi[c] = x[c];
        }
    }
    C->rmax2 = rmax * rmax;
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->npairs; ++k) {
        start[s->pi[k] + 1]++;
        start[s->pj[k] + 1]++;
    }
    for (i = 0; i < n; ++i) start[i + 1] += start[i];
    for (k = 0; k < s->npairs; ++k) { /* start[i] runs ahead as a fill cursor ... */
        adjn[start[s->pi[k]]] = s->pj[k];
        adj[start[s->pi[k]]++] = k;
        adjn[start[s->pj[k]]] = s->pi[k];
        adj[start[s->pj[k]]++] = k;
    }
    for (i = n; i > 0; --i) start[i] = start[i - 1]; /* ... and is shifted back */
    start[0] = 0;
    for (i = 0; i < n; ++i) stamp[i] = -1;
    for (i = 0; i < n; ++i)
        for (k = start[i]; k < start[i + 1]; ++k) {
            int j = adjn[k];
            if (stamp[j] == i) {
                *w = adj[k];
                return CD_ERR_DUPLICATE_LINK;
            }
            stamp[j] = i;
        }
    *start_out = start;
    *adj_out = adj;
    *adjn_out = adjn;
    return CD_OK;
}

/* Signed distance from x to boundary plane p, and its unit outward normal. */
CD_FN double cd__cells_plane_h(const cd_cells_spec *s, int p, const double x[3], double nrm[3]) {
    nrm[0] = nrm[1] = nrm[2] = 0;
    if (p < 2 * s->dim) {
        int c = p / 2;
        nrm[c] = p % 2 ? 1.0 : -1.0;
        return p % 2 ? s->hi[c] - x[c] : x[c] - s->lo[c];
    } else {
        double a[3], b, an;
        cd__cells_user_plane(s, p - 2 * s->dim, x, a, &b);
        an = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        nrm[0] = a[0] / an;
        nrm[1] = a[1] / an;
        nrm[2] = a[2] / an;
        return b / an;
    }
}

/* d_ij, h_i (from pi[k]'s centre) and the unit normal from pi[k] to pj[k]. */
CD_FN double cd__cells_pair_geom(const cd_cells_spec *s, int k, double *hi, double nrm[3]) {
    int i = s->pi[k], j = s->pj[k];
    double xi[3], xj[3], ri = cd__cells_rad(s, i), rj = cd__cells_rad(s, j), d;
    cd__cells_pos(s, i, xi);
    cd__cells_pos(s, j, xj);
    nrm[0] = xj[0] - xi[0];
    nrm[1] = xj[1] - xi[1];
    nrm[2] = xj[2] - xi[2];
    d = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    if (d > 0) {
        nrm[0] /= d; nrm[1] /= d; nrm[2] /= d;
        *hi = (d * d + (ri - rj) * (ri + rj)) / (2 * d);
    } else
        *hi = 0;
    return d;
}

CD_FN int cd__cells_real_ok(double v) { return cd__cells_finite((double)(cd_real)v); }

/* Coordinate c of pair k's face centroid: the area-weighted mean of both sides'
   pieces (their moments sclo, schi, their total tot), or the plane's foot on the
   line of centres for a face of measure 0. */
CD_FN double cd__cells_face_centroid(const cd_cells_spec *s, int k, double tot, const double *sclo,
                                     const double *schi, int c) {
    size_t e = (size_t)s->dim * (size_t)k + (size_t)c;
    double xi[3], nrm[3], h;
    if (tot > 0) return (sclo[e] + schi[e]) / tot;
    (void)cd__cells_pair_geom(s, k, &h, nrm);
    cd__cells_pos(s, s->pi[k], xi);
    return xi[c] + h * nrm[c];
}

/* ---- cells of every particle --------------------------------------------------- */

/* The order cd_cells_compute visits the particles in: bucketed on a grid of at most n
   cells over the box, row by row, so that cells built one after the other share their
   neighbours' data in cache whatever the order of the caller's arrays. cnt has n + 2. */
CD_FN void cd__cells_visit_order(const cd_cells_spec *s, int *ord, int *cnt) {
    int nc[3] = {1, 1, 1}, c, i, ncell = 1, n = s->n;
    double w, vol = 1;
    for (c = 0; c < s->dim; ++c) vol *= s->hi[c] - s->lo[c];
    w = pow(vol / (n > 0 ? n : 1), 1.0 / s->dim);
    if (!(w > 0)) /* the volume underflowed: one cell, w as wide as the box */
        for (c = 0; c < s->dim; ++c)
            if (s->hi[c] - s->lo[c] > w) w = s->hi[c] - s->lo[c];
    for (;;) {
        double total = 1;
        for (c = 0; c < s->dim; ++c) {
            double k = floor((s->hi[c] - s->lo[c]) / w);
            nc[c] = k >= 1 ? (k < 1e9 ? (int)k : 1000000000) : 1;
            total *= nc[c];
        }
        if (total <= (n > 1 ? n : 1) || !(w < HUGE_VAL)) break;
        w *= 1.25;
    }
    for (c = 0; c < s->dim; ++c) ncell *= nc[c];
    memset(cnt, 0, sizeof(int) * ((size_t)ncell + 1));
    for (i = 0; i < n; ++i) {
        double x[3];
        int id = 0;
        cd__cells_pos(s, i, x);
        for (c = s->dim - 1; c >= 0; --c) {
            double u = (x[c] - s->lo[c]) / (s->hi[c] - s->lo[c]) * nc[c];
            int k = u > 0 ? (u < nc[c] ? (int)u : nc[c] - 1) : 0;
            id = id * nc[c] + k;
        }
        ord[i] = id; /* the cell for now */
        cnt[id + 1]++;
    }
    for (c = 0; c < ncell; ++c) cnt[c + 1] += cnt[c];
    for (i = 0; i < n; ++i) { /* cell -> position; then invert in place via cnt as cursor */
        int id = ord[i];
        ord[i] = cnt[id]++;
    }
    for (i = 0; i < n; ++i) cnt[ord[i]] = i; /* cnt[position] = particle */
    memcpy(ord, cnt, sizeof(int) * (size_t)n);
}

/* Computes every cell, face and boundary face (the section's doc block). On CD_OK the
   arrays of o, o->n_bfaces and o->stats are written; on CD_ERR_OUTPUT_CAPACITY only
   o->n_bfaces (the count needed); on any other status nothing. *where (if not NULL):
   the particle, pair or plane of the fault, -1 when none. */
CD_FN int cd_cells_compute(const cd_cells_spec *s, cd_cells_out *o, void *work, size_t work_bytes,
                           long *where) {
    cd__cells_lay L;
    cd__cells_ctx C;
    cd_cells_stats stats;
    int *start, *adj, *adjn, *sbp, *sbq, *ord, *bpos, i, k, c, t, v, dim, st, nbf = 0;
    double *sm, *slo, *shi, *sclo = NULL, *schi = NULL, *sba, *sbc = NULL;
    char *base;
    long w = -1;
    if (where) *where = -1;
    if (!o) return CD_ERR_INVALID_ARGUMENT;
    if ((st = cd__cells_check_spec(s, &w)) != CD_OK) {
        if (where) *where = w;
        return st;
    }
    if ((s->n > 0 && !o->measure) || (s->npairs > 0 && !o->face) || o->bf_cap < 0 ||
        (o->bf_cap > 0 && (!o->bf_particle || !o->bf_plane || !o->bf_face || !o->bf_h)))
        return CD_ERR_INVALID_ARGUMENT;
    if (!cd__cells_layout(s, o, &L)) return CD_ERR_INVALID_ARGUMENT;
    if ((st = cd__cells_check_work(work, work_bytes, L.total)) != CD_OK) return st;
    if ((st = cd__cells_setup(s, &L, work, &C, &start, &adj, &adjn, &w)) != CD_OK) {
        if (where) *where = w;
        return st;
    }
    dim = s->dim;
    base = (char *)work;
    sm = (double *)(void *)(base + L.sm);
    slo = (double *)(void *)(base + L.slo);
    shi = (double *)(void *)(base + L.shi);
    sbp = (int *)(void *)(base + L.sbp);
    sbq = (int *)(void *)(base + L.sbq);
    sba = (double *)(void *)(base + L.sba);
    if (L.sclo) {
        sclo = (double *)(void *)(base + L.sclo);
        schi = (double *)(void *)(base + L.schi);
        memset(sclo, 0, sizeof(double) * (size_t)dim * (size_t)s->npairs);
        memset(schi, 0, sizeof(double) * (size_t)dim * (size_t)s->npairs);
    }
    if (L.sbc) sbc = (double *)(void *)(base + L.sbc);
    memset(slo, 0, sizeof(double) * (size_t)s->npairs);
    memset(shi, 0, sizeof(double) * (size_t)s->npairs);
    memset(&stats, 0, sizeof stats);
    ord = (int *)(void *)(base + L.ord);
    cd__cells_visit_order(s, ord, (int *)(void *)(base + L.gcnt));
    for (v = 0; v < s->n; ++v) {
        double xi[3], ri;
        int ncand;
        i = ord[v];
        ri = cd__cells_rad(s, i);
        ncand = start[i + 1] - start[i];
        memcpy(C.nbi, adj + start[i], sizeof(int) * (size_t)ncand);
        memcpy(C.nbj, adjn + start[i], sizeof(int) * (size_t)ncand);
        st = cd__cells_build(&C, i, ncand);
        if (st != CD_OK) {
            if (where) *where = st == CD_ERR_COINCIDENT ? C.bad_pair : i;
            return st;
        }
        sm[i] = C.measure;
        if (C.empty) {
            stats.n_empty++;
            continue;
        }
        if (C.P.nv > stats.max_vertices) stats.max_vertices = C.P.nv;
        if (C.ncf > stats.max_faces) stats.max_faces = C.ncf;
        {
            double R = sqrt(C.R2), need = R + sqrt(R * R + C.rmax2 - ri * ri);
            if (need > stats.rc_needed) stats.rc_needed = need;
        }
        cd__cells_pos(s, i, xi);
        for (t = 0; t < C.ncf; ++t) {
            int ow = C.cfo[t];
            double m = C.cfm[t];
            const double *cc = C.cfc + 3 * t;
            if (ow >= 0) {
                int lo_side = i == (s->pi[ow] < s->pj[ow] ? s->pi[ow] : s->pj[ow]);
                double *acc = lo_side ? slo : shi, *mom = lo_side ? sclo : schi;
                acc[ow] += m;
                if (mom)
                    for (c = 0; c < dim; ++c) mom[(size_t)dim * (size_t)ow + (size_t)c] += m * (xi[c] + cc[c]);
            } else if (m > 0) {
                if (nbf < o->bf_cap) {
                    sbp[nbf] = i;
                    sbq[nbf] = -1 - ow;
                    sba[nbf] = m;
                    if (sbc)
                        for (c = 0; c < dim; ++c) sbc[(size_t)dim * (size_t)nbf + (size_t)c] = xi[c] + cc[c];
                }
                if (nbf < 2147483647) ++nbf;
            }
        }
    }
    if (nbf > o->bf_cap) {
        o->n_bfaces = nbf;
        return CD_ERR_OUTPUT_CAPACITY;
    }
    for (i = 0; i < s->n; ++i) {
        stats.total_measure += sm[i];
        if (!cd__cells_real_ok(sm[i])) {
            if (where) *where = i;
            return CD_ERR_NON_FINITE;
        }
    }
    for (k = 0; k < s->npairs; ++k) { /* the mean of the two sides (into slo), the mismatch */
        double a = (slo[k] + shi[k]) / 2;
        if (slo[k] != shi[k]) {
            double nrm[3], h, d = cd__cells_pair_geom(s, k, &h, nrm), sc = dim == 3 ? d * d : d;
            double mis = fabs(slo[k] - shi[k]) / (sc > 0 ? sc : 1.0);
            if (mis > stats.max_mismatch) stats.max_mismatch = mis;
        }
        if (!cd__cells_real_ok(a)) {
            if (where) *where = k;
            return CD_ERR_NON_FINITE;
        }
        if (o->h_i || o->h_j) {
            double nrm[3], h, d = cd__cells_pair_geom(s, k, &h, nrm);
            if (!cd__cells_real_ok(h) || !cd__cells_real_ok(d - h)) {
                if (where) *where = k;
                return CD_ERR_NON_FINITE;
            }
        }
        shi[k] = slo[k] + shi[k]; /* the total, for the centroids */
        slo[k] = a;
        if (o->face_centroid)
            for (c = 0; c < dim; ++c)
                if (!cd__cells_real_ok(cd__cells_face_centroid(s, k, shi[k], sclo, schi, c))) {
                    if (where) *where = k;
                    return CD_ERR_NON_FINITE;
                }
    }
    for (t = 0; t < nbf; ++t) { /* boundary faces: measure, distance, centroid */
        double x[3], nrm[3];
        int bad = !cd__cells_real_ok(sba[t]);
        cd__cells_pos(s, sbp[t], x);
        bad = bad || !cd__cells_real_ok(cd__cells_plane_h(s, sbq[t], x, nrm));
        for (c = 0; sbc && c < dim; ++c) bad = bad || !cd__cells_real_ok(sbc[(size_t)dim * (size_t)t + (size_t)c]);
        if (bad) {
            if (where) *where = sbp[t];
            return CD_ERR_NON_FINITE;
        }
    }
    /* success: write everything */
    for (i = 0; i < s->n; ++i) o->measure[i] = (cd_real)sm[i];
    for (k = 0; k < s->npairs; ++k) {
        o->face[k] = (cd_real)slo[k];
        if (o->h_i || o->h_j || o->face_centroid) {
            double nrm[3], h, d = cd__cells_pair_geom(s, k, &h, nrm);
            if (o->h_i) o->h_i[k] = (cd_real)h;
            if (o->h_j) o->h_j[k] = (cd_real)(d - h);
            if (o->face_centroid)
                for (c = 0; c < dim; ++c)
                    o->face_centroid[(size_t)dim * (size_t)k + (size_t)c] =
                        (cd_real)cd__cells_face_centroid(s, k, shi[k], sclo, schi, c);
        }
    }
    /* the boundary faces by particle (a counting sort of the staged list) */
    bpos = (int *)(void *)(base + L.stamp);
    memset(bpos, 0, sizeof(int) * ((size_t)s->n + 1));
    for (t = 0; t < nbf; ++t) bpos[sbp[t] + 1]++;
    for (i = 0; i < s->n; ++i) bpos[i + 1] += bpos[i];
    for (t = 0; t < nbf; ++t) {
        double x[3], nrm[3];
        int e = bpos[sbp[t]]++;
        cd__cells_pos(s, sbp[t], x);
        o->bf_particle[e] = sbp[t];
        o->bf_plane[e] = sbq[t];
        o->bf_face[e] = (cd_real)sba[t];
        o->bf_h[e] = (cd_real)cd__cells_plane_h(s, sbq[t], x, nrm);
        if (o->bf_centroid)
            for (c = 0; c < dim; ++c)
                o->bf_centroid[(size_t)dim * (size_t)e + (size_t)c] = (cd_real)sbc[(size_t)dim * (size_t)t + (size_t)c];
    }
    o->n_bfaces = nbf;
    o->stats = stats;
    return CD_OK;
}

/* Face t of the cell of particle i (centre xi, radius ri) just built in C. */
CD_FN void cd__cells_face_of(const cd_cells_spec *s, const cd__cells_ctx *C, int t, int i, const double xi[3],
                             double ri, cd_cells_face *f) {
    int ow = C->cfo[t], c;
    f->owner = ow;
    f->measure = C->cfm[t];
    for (c = 0; c < 3; ++c) f->centroid[c] = (c < s->dim ? xi[c] : 0.0) + C->cfc[3 * t + c];
    if (ow >= 0) {
        double a[3], b, d;
        cd__cells_pair_plane(s, ow, i, xi, ri, a, &b);
        d = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (c = 0; c < 3; ++c) f->normal[c] = a[c] / d;
        f->h = b / d;
    } else if (ow == CD__CELLS_ART) {
        f->normal[0] = f->normal[1] = f->normal[2] = 0;
        f->h = 0;
    } else
        f->h = cd__cells_plane_h(s, -1 - ow, xi, f->normal);
}

/* One cell with its faces: for tests, output and inspection. faces[0..cap-1] gets each
   face (owner, measure, h, unit normal, centroid), *nfaces their count (also when it
   exceeds cap: CD_ERR_OUTPUT_CAPACITY, nothing else written), *measure the cell's
   measure. Same validation and statuses as cd_cells_compute (CD_ERR_NON_FINITE, *where
   = i, when a value would not be finite in cd_real; work from
   cd_cells_work_bytes(s, NULL) or with any o). Costs O(n + npairs) for the grouping. */
CD_FN int cd_cells_cell(const cd_cells_spec *s, int i, cd_cells_face *faces, int cap, int *nfaces,
                        double *measure, void *work, size_t work_bytes, long *where) {
    cd__cells_lay L;
    cd__cells_ctx C;
    int *start, *adj, *adjn, st, t, c, ncand, bad;
    double xi[3], ri;
    long w = -1;
    if (where) *where = -1;
    if ((st = cd__cells_check_spec(s, &w)) != CD_OK) {
        if (where) *where = w;
        return st;
    }
    if (i < 0 || i >= s->n || !nfaces || !measure || cap < 0 || (cap > 0 && !faces)) return CD_ERR_INVALID_ARGUMENT;
    if (!cd__cells_layout(s, NULL, &L)) return CD_ERR_INVALID_ARGUMENT;
    if ((st = cd__cells_check_work(work, work_bytes, L.total)) != CD_OK) return st;
    if ((st = cd__cells_setup(s, &L, work, &C, &start, &adj, &adjn, &w)) != CD_OK) {
        if (where) *where = w;
        return st;
    }
    ncand = start[i + 1] - start[i];
    memcpy(C.nbi, adj + start[i], sizeof(int) * (size_t)ncand);
    memcpy(C.nbj, adjn + start[i], sizeof(int) * (size_t)ncand);
    if ((st = cd__cells_build(&C, i, ncand)) != CD_OK) {
        if (where) *where = st == CD_ERR_COINCIDENT ? C.bad_pair : i;
        return st;
    }
    cd__cells_pos(s, i, xi);
    ri = cd__cells_rad(s, i);
    /* what cd_cells_compute refuses (a value not finite in cd_real), before anything is written */
    bad = !cd__cells_real_ok(C.measure);
    for (t = 0; t < C.ncf && !bad; ++t) {
        cd_cells_face f;
        cd__cells_face_of(s, &C, t, i, xi, ri, &f);
        bad = !cd__cells_real_ok(f.measure) || !cd__cells_real_ok(f.h);
        for (c = 0; c < 3; ++c) bad = bad || !cd__cells_real_ok(f.centroid[c]) || !cd__cells_finite(f.normal[c]);
    }
    if (bad) {
        if (where) *where = i;
        return CD_ERR_NON_FINITE;
    }
    *nfaces = C.ncf;
    if (C.ncf > cap) return CD_ERR_OUTPUT_CAPACITY;
    for (t = 0; t < C.ncf; ++t) cd__cells_face_of(s, &C, t, i, xi, ri, faces + t);
    *measure = C.measure;
    return CD_OK;
}

/* ---- candidate pairs: every pair closer than rc, by a cell grid ------------------ */

/* Offsets of the work block of cd_cells_pairs. */
typedef struct cd__cells_play {
    size_t cid, start, order, sx, total;
} cd__cells_play;

CD_FN int cd__cells_pairs_layout(int n, cd__cells_play *L) {
    size_t off = 0, m = (size_t)(n > 0 ? n : 0);
    int ok = n >= 0;
    ok = ok && cd__cells_take(&off, m + 1, sizeof(int), &L->cid);
    ok = ok && cd__cells_take(&off, m + 2, sizeof(int), &L->start);
    ok = ok && cd__cells_take(&off, m + 1, sizeof(int), &L->order);
    ok = ok && m <= ((size_t)-1) / 8 && cd__cells_take(&off, 3 * m + 1, sizeof(double), &L->sx);
    L->total = cd__cells_align(off);
    return ok && L->total >= off;
}

/* Bytes of scratch cd_cells_pairs needs for n particles (0 for n < 0 or overflow). */
CD_FN size_t cd_cells_pairs_work_bytes(int n) {
    cd__cells_play L;
    return cd__cells_pairs_layout(n, &L) ? L.total : 0;
}

/* The grid of cd_cells_pairs: at most max(n, 1) cells, each at least rc wide. */
typedef struct cd__cells_grid {
    int dim, nc[3];
    double lo[3], inv[3];
} cd__cells_grid;

CD_FN int cd__cells_grid_index(const cd__cells_grid *g, const double x[3], int ix[3]) {
    int c, id = 0;
    ix[2] = 0;
    for (c = g->dim - 1; c >= 0; --c) {
        double u = (x[c] - g->lo[c]) * g->inv[c];
        int k = u > 0 ? (u < g->nc[c] ? (int)u : g->nc[c] - 1) : 0;
        ix[c] = k;
        id = id * g->nc[c] + k;
    }
    return id;
}

/* |(ex, ey, ez)| < rc without squares that overflow or underflow (the test of
   cd_cells_pairs when rc^2 is not a normal double): every pair for rc = HUGE_VAL. */
CD_FN int cd__cells_closer(double ex, double ey, double ez, double rc) {
    double m = fabs(ex), t;
    if (rc == HUGE_VAL) return 1;
    if (fabs(ey) > m) m = fabs(ey);
    if (fabs(ez) > m) m = fabs(ez);
    if (!(m > 0)) return m == 0;
    t = rc / m; /* the distance / m is in [1, sqrt 3] */
    if (t > 2) return 1;
    ex /= m; ey /= m; ez /= m;
    return ex * ex + ey * ey + ez * ez < t * t;
}

/* Every pair (i < j) of the n centres closer than rc (rc = HUGE_VAL: every pair), in
   O(n) for a bounded density: the centres are bucketed into a grid of cells at least rc
   wide (a counting sort, so each cell's coordinates are contiguous) and each cell is
   compared with itself and the 4 (2D) or 13 (3D) cells of its forward half shell, so
   each pair is tested once. pi[k] < pj[k], in grid order. Writes *npairs = the number found; when it exceeds cap returns
   CD_ERR_OUTPUT_CAPACITY and writes nothing else (so cap = 0 with NULL arrays counts).
   CD_ERR_NON_FINITE for a non-finite centre. */
CD_FN int cd_cells_pairs(int dim, int n, const cd_real *x, const cd_real *y, const cd_real *z, double rc,
                         int cap, int *pi, int *pj, int *npairs, void *work, size_t work_bytes) {
    cd__cells_grid g;
    cd__cells_play L;
    double mn[3] = {0, 0, 0}, mx[3] = {0, 0, 0}, cell, rc2 = rc * rc, *sx;
    int *cid, *start, *order, i, c, pass, ncell = 1, st, extreme = !(rc2 >= DBL_MIN && rc2 < HUGE_VAL);
    long count = 0;
    if ((dim != 2 && dim != 3) || n < 0 || !npairs || !(rc > 0) || cap < 0 || (cap > 0 && (!pi || !pj)) ||
        (n > 0 && (!x || !y || (dim == 3 && !z))) || !cd__cells_pairs_layout(n, &L))
        return CD_ERR_INVALID_ARGUMENT;
    if ((st = cd__cells_check_work(work, work_bytes, L.total)) != CD_OK) return st;
    for (i = 0; i < n; ++i) {
        double p[3];
        p[0] = (double)x[i];
        p[1] = (double)y[i];
        p[2] = dim == 3 ? (double)z[i] : 0.0;
        for (c = 0; c < dim; ++c) {
            if (!cd__cells_finite(p[c])) return CD_ERR_NON_FINITE;
            if (i == 0 || p[c] < mn[c]) mn[c] = p[c];
            if (i == 0 || p[c] > mx[c]) mx[c] = p[c];
        }
    }
    g.dim = dim;
    cell = rc < HUGE_VAL ? rc : 0;
    for (;;) { /* widen the cells until there are at most max(n, 1) */
        double total = 1;
        for (c = 0; c < dim; ++c) {
            double e = mx[c] - mn[c], k = cell > 0 ? floor(e / cell) : 1;
            if (!(k >= 1)) k = 1;
            if (k > 1e9) k = 1e9;
            g.nc[c] = (int)k;
            total *= k;
        }
        if (total <= (n > 1 ? n : 1)) break;
        cell = cell * 1.25 > cell ? cell * 1.25 : 2 * cell; /* a denormal rc grows too */
    }
    for (c = 0; c < 3; ++c) {
        g.lo[c] = c < dim ? mn[c] : 0;
        g.inv[c] = c < dim && mx[c] > mn[c] ? g.nc[c] / (mx[c] - mn[c]) : 0;
        if (c >= dim) g.nc[c] = 1;
        ncell *= g.nc[c];
    }
    cid = (int *)(void *)((char *)work + L.cid);
    start = (int *)(void *)((char *)work + L.start);
    order = (int *)(void *)((char *)work + L.order);
    sx = (double *)(void *)((char *)work + L.sx);
    memset(start, 0, sizeof(int) * ((size_t)ncell + 1));
    for (i = 0; i < n; ++i) { /* counting sort by cell, ascending index within a cell */
        double p[3];
        int ix[3];
        p[0] = (double)x[i];
        p[1] = (double)y[i];
        p[2] = dim == 3 ? (double)z[i] : 0.0;
        cid[i] = cd__cells_grid_index(&g, p, ix);
        start[cid[i] + 1]++;
    }
    for (c = 0; c < ncell; ++c) start[c + 1] += start[c];
    for (i = 0; i < n; ++i) order[start[cid[i]]++] = i;
    for (c = ncell; c > 0; --c) start[c] = start[c - 1];
    start[0] = 0;
    for (i = 0; i < n; ++i) {
        int j = order[i];
        sx[3 * i] = (double)x[j];
        sx[3 * i + 1] = (double)y[j];
        sx[3 * i + 2] = dim == 3 ? (double)z[j] : 0.0;
    }
    for (pass = 0; pass < 2; ++pass) {
        int cell_id;
        if (pass == 1) {
            if (count > cap) {
                *npairs = count > 2147483647L ? 2147483647 : (int)count;
                return CD_ERR_OUTPUT_CAPACITY;
            }
            count = 0;
        }
        for (cell_id = 0; cell_id < ncell; ++cell_id) { /* the cell and its forward half shell */
            int cx = cell_id % g.nc[0], cy = (cell_id / g.nc[0]) % g.nc[1], cz = cell_id / (g.nc[0] * g.nc[1]), off;
            for (off = 0; off < (dim == 3 ? 14 : 5); ++off) {
                /* offset 0 is the cell itself; then (dz, dy, dx) whose first non-zero is positive */
                static const int o3[14][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, -1}, {0, 1, 0}, {0, 1, 1}, {1, -1, -1}, {1, -1, 0},
                                              {1, -1, 1}, {1, 0, -1}, {1, 0, 0}, {1, 0, 1}, {1, 1, -1}, {1, 1, 0}, {1, 1, 1}};
                static const int o2[5][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, -1}, {0, 1, 0}, {0, 1, 1}};
                const int *d = dim == 3 ? o3[off] : o2[off];
                int nx = cx + d[2], ny = cy + d[1], nz = cz + d[0], other, t, u;
                if (nx < 0 || nx >= g.nc[0] || ny < 0 || ny >= g.nc[1] || nz < 0 || nz >= g.nc[2]) continue;
                other = (nz * g.nc[1] + ny) * g.nc[0] + nx;
                for (t = start[cell_id]; t < start[cell_id + 1]; ++t) {
                    const double *p = sx + 3 * t;
                    for (u = off == 0 ? t + 1 : start[other]; u < start[other + 1]; ++u) {
                        const double *q = sx + 3 * u;
                        double ex = q[0] - p[0], ey = q[1] - p[1], ez = q[2] - p[2];
                        if (!(ex * ex + ey * ey + ez * ez < rc2) && !(extreme && cd__cells_closer(ex, ey, ez, rc)))
                            continue;
                        if (pass == 1) {
                            int a = order[t], b = order[u];
                            pi[count] = a < b ? a : b;
                            pj[count] = a < b ? b : a;
                        }
                        ++count;
                    }
                }
            }
        }
    }
    *npairs = (int)count;
    return CD_OK;
}

/* ---- conductances from the cells ------------------------------------------------- */

/* g[k] = D_m A_k / d_k for every pair (0 where the face is 0 or the centres coincide):
   the link conductances of cd_links.g. D_m >= 0 finite. o->face from cd_cells_compute.
   g is written only on CD_OK (CD_ERR_NON_FINITE if a value is not finite as cd_real). */
CD_FN int cd_cells_links(const cd_cells_spec *s, const cd_cells_out *o, double D_m, cd_real *g) {
    int k, pass;
    long w;
    if (!o || cd__cells_check_spec(s, &w) != CD_OK || !(D_m >= 0) || !cd__cells_finite(D_m) ||
        (s->npairs > 0 && (!o->face || !g)))
        return CD_ERR_INVALID_ARGUMENT;
    for (pass = 0; pass < 2; ++pass)
        for (k = 0; k < s->npairs; ++k) {
            double nrm[3], h, d = cd__cells_pair_geom(s, k, &h, nrm), a = (double)o->face[k];
            double v = a > 0 && d > 0 ? D_m * a / d : 0.0;
            if (pass == 0 && (!cd__cells_finite(a) || a < 0 || !cd__cells_real_ok(v))) return CD_ERR_NON_FINITE;
            if (pass == 1) g[k] = (cd_real)v;
        }
    return CD_OK;
}

/* Boundary faces to held or outside concentrations: for every boundary face b of o
   whose plane p has a finite plane_c[p] (NaN: sealed, no flux), k_b = D_m A_b / h_b
   joins the cell to the concentration plane_c[p]. Writes, for every particle,
   k_env[i] = sum of its k_b and c_env[i] = sum k_b plane_c / k_env[i] (0, 0 where it
   has none): the exposure of cd_particles (set role CD_EXPOSED where k_env > 0).
   Several held faces of one cell combine exactly (sum k_b (c_b - c) = k (c_env - c)),
   summed in double over each particle's run of faces (cd_cells_compute lists them by
   particle), so a single held value comes out exact in c_env.
   plane_c has 2 dim + nplanes entries. A held face with h_b <= 0 (a centre outside
   the plane) is CD_ERR_FACE_BEHIND, *where = the face. Nothing written on failure. */
CD_FN int cd_cells_boundary(const cd_cells_spec *s, const cd_cells_out *o, double D_m, const double *plane_c,
                            cd_real *k_env, cd_real *c_env, long *where) {
    int t, i, np, ek = 0, ec = 0;
    long w;
    double ktot = 0, cmax = 0;
    if (where) *where = -1;
    if (!o || cd__cells_check_spec(s, &w) != CD_OK || !(D_m >= 0) || !cd__cells_finite(D_m) || !plane_c ||
        (s->n > 0 && (!k_env || !c_env)) || o->n_bfaces < 0 || o->n_bfaces > o->bf_cap ||
        (o->n_bfaces > 0 && (!o->bf_particle || !o->bf_plane || !o->bf_face || !o->bf_h)))
        return CD_ERR_INVALID_ARGUMENT;
    np = 2 * s->dim + s->nplanes;
    for (t = 0; t < o->n_bfaces; ++t) { /* validate first: nothing written on failure */
        int p = o->bf_plane[t];
        double a = (double)o->bf_face[t], h = (double)o->bf_h[t];
        if (where) *where = t;
        if (o->bf_particle[t] < 0 || o->bf_particle[t] >= s->n || p < 0 || p >= np) return CD_ERR_INDEX_RANGE;
        if (!cd__cells_finite(a) || !cd__cells_finite(h) || a < 0) return CD_ERR_NON_FINITE;
        if (plane_c[p] != plane_c[p] || a == 0) continue;
        if (!cd__cells_real_ok(plane_c[p])) return CD_ERR_NON_FINITE;
        if (!(h > 0)) return CD_ERR_FACE_BEHIND;
        ktot += D_m * a / h; /* bounds every particle's k_env */
        if (!cd__cells_real_ok(ktot)) return CD_ERR_NON_FINITE;
        if (fabs(plane_c[p]) > cmax) cmax = fabs(plane_c[p]);
    }
    if (where) *where = -1;
    /* sum k_b c_b may overflow where c_env, their weighted mean, does not: where
       it could, the weights are summed in k_b / 2^ek and the values in c / 2^ec
       (powers of two just above the total k and the largest |c|) */
    if (!(ktot * cmax <= 1e300)) {
        (void)frexp(ktot, &ek);
        (void)frexp(cmax, &ec);
    }
    for (i = 0; i < s->n; ++i) k_env[i] = c_env[i] = 0;
    for (t = 0; t < o->n_bfaces;) { /* each particle's run of faces summed in double */
        double K = 0, KC = 0;
        i = o->bf_particle[t];
        for (; t < o->n_bfaces && o->bf_particle[t] == i; ++t) {
            int p = o->bf_plane[t];
            double a = (double)o->bf_face[t], kb;
            if (plane_c[p] != plane_c[p] || a == 0) continue;
            kb = D_m * a / (double)o->bf_h[t];
            K += kb;
            KC += ldexp(kb, -ek) * ldexp(plane_c[p], -ec);
        }
        if (K > 0) {
            if (k_env[i] > 0) { /* a second run of the same particle (an unsorted list) */
                KC += ldexp((double)k_env[i], -ek) * ldexp((double)c_env[i], -ec);
                K += (double)k_env[i];
            }
            k_env[i] = (cd_real)K;
            c_env[i] = (cd_real)ldexp(KC / ldexp(K, -ek), ec);
        }
    }
    return CD_OK;
}

/* Pair k's face opened to the outside (a crack through it): *k_i = D_m A_k / h_i on
   the side of s->pi[k], *k_j = D_m A_k / h_j on the side of s->pj[k], to add to
   k_env with the outside concentration in c_env. Both 0 for a face of measure 0.
   CD_ERR_FACE_BEHIND when the face has measure but lies at or behind a centre. */
CD_FN int cd_cells_opening(const cd_cells_spec *s, const cd_cells_out *o, int k, double D_m, double *k_i,
                           double *k_j) {
    double nrm[3], h, d, a;
    if (!s || !o || !o->face || !s->pi || !s->pj || k < 0 || k >= s->npairs || !k_i || !k_j || !(D_m >= 0) ||
        !cd__cells_finite(D_m) || s->pi[k] < 0 || s->pi[k] >= s->n || s->pj[k] < 0 || s->pj[k] >= s->n ||
        (s->dim != 2 && s->dim != 3) || !s->x || !s->y || (s->dim == 3 && !s->z))
        return CD_ERR_INVALID_ARGUMENT;
    d = cd__cells_pair_geom(s, k, &h, nrm);
    a = (double)o->face[k];
    if (!cd__cells_finite(a) || a < 0) return CD_ERR_NON_FINITE;
    if (a == 0) {
        *k_i = *k_j = 0;
        return CD_OK;
    }
    if (!(h > 0) || !(d - h > 0)) return CD_ERR_FACE_BEHIND;
    *k_i = D_m * a / h;
    *k_j = D_m * a / (d - h);
    return CD_OK;
}

/* ---- Crank: the sphere -----------------------------------------------------------

   CRANK'S SPHERE (plain double, independent of CD_REAL)
   Sphere of radius a, surface held at C1, C0 inside at t = 0, tau = D t / a^2,
   rho = r / a (Crank, The Mathematics of Diffusion, 2nd ed., 6.3.1):
     profile   (C - C0)/(C1 - C0) = 1 + (2/(pi rho)) sum_n (-1)^n/n sin(n pi rho) e^{-n^2 pi^2 tau}
               (6.18; at rho = 0: 1 + 2 sum_n (-1)^n e^{-n^2 pi^2 tau})   cd_sphere_profile
     loss      M_t/M_inf = 1 - (6/pi^2) sum_n e^{-n^2 pi^2 tau} / n^2         (6.20)
     short t   M_t/M_inf = 6 sqrt(tau) [1/sqrt(pi) + 2 sum_n ierfc(n/sqrt(tau))] - 3 tau   (6.21)
     half time tau_1/2 = 0.030535... (root of 6.20 = 1/2, cd_sphere_half_tau)
   Truncation, 6.20 after N terms: the terms fall by at least e^{-(2N+3) pi^2 tau} from
   one to the next beyond N + 1, so the omitted sum is at most
       (6/pi^2) e^{-(N+1)^2 pi^2 tau} / ((N+1)^2 (1 - e^{-(2N+3) pi^2 tau})),
   and never more than (6/pi^2)(1/(N+1)^2 + 1/(N+1)) (the sum of 1/n^2 beyond N; this
   is the bound at tau = 0)                                        cd_sphere_loss_tail.
   6.21 after N image terms: every term is positive and ierfc(x) <= e^{-x^2}/(2 x^2
   sqrt(pi)) (from erfc(x) > (2/sqrt(pi)) e^{-x^2}/(x + sqrt(x^2 + 2)), A&S 7.1.13), so
   the omitted sum is at most
       6 tau^{3/2} e^{-(N+1)^2/tau} / ((N+1)^2 sqrt(pi) (1 - e^{-(2N+3)/tau}))
                                                                   cd_sphere_loss_short_tail.
   cd_sphere_loss(tau, tol): below CD_SPHERE_SHORT_TAU = 0.1 the short-time series
   with the fewest terms whose bound is below tol (one term for tau < 0.02 at tol 1e-16,
   two at 0.1), above it 6.20 with the fewest terms whose bound is below tol (7 at
   tau = 0.1, 3 at 1). Measured: see tests/test_cells.c (against a method-of-lines
   solution with GSL's msbdf, Richardson-extrapolated, and each series against the other).
*/

/* Below this tau cd_sphere_loss uses the short-time series. */
#define CD_SPHERE_SHORT_TAU 0.1

/* Of the first nterms terms whose exponent is n^2 pi^2 tau (n = 1, 2, ...), a count
   beyond which every exponent is above 745 (the terms the sums below skip): the loops
   start there, O(min(nterms, sqrt(745 / tau) / pi)). */
CD_FN int cd__sphere_terms_used(double tau, int nterms) {
    double cut;
    if (!(tau > 0)) return nterms;
    cut = sqrt(745 / tau) / CD__CELLS_PI + 2;
    return cut < nterms ? (int)cut : nterms;
}

/* Crank 6.20 with the first nterms terms, smallest first. NaN for tau < 0. */
CD_FN double cd_sphere_loss_terms(double tau, int nterms) {
    double sum = 0;
    int n;
    if (!(tau >= 0)) return (double)NAN;
    for (n = cd__sphere_terms_used(tau, nterms); n >= 1; --n) {
        double e = (double)n * n * CD__CELLS_PI * CD__CELLS_PI * tau;
        if (e < 745) sum += exp(-e) / ((double)n * n);
    }
    return 1 - 6 / (CD__CELLS_PI * CD__CELLS_PI) * sum;
}

/* Upper bound on what 6.20 omits after nterms terms (nterms < 0 counts as 0). NaN for tau < 0. */
CD_FN double cd_sphere_loss_tail(double tau, int nterms) {
    double m = (nterms > 0 ? nterms : 0) + 1.0, plain = 1 / (m * m) + 1 / m, q, geo;
    if (!(tau >= 0)) return (double)NAN;
    q = 1 - exp(-(2 * m + 1) * CD__CELLS_PI * CD__CELLS_PI * tau);
    geo = q > 0 ? exp(-m * m * CD__CELLS_PI * CD__CELLS_PI * tau) / (m * m * q) : HUGE_VAL;
    return 6 / (CD__CELLS_PI * CD__CELLS_PI) * (geo < plain ? geo : plain);
}

/* ierfc(x) = integral of erfc from x to infinity = e^{-x^2}/sqrt(pi) - x erfc(x). */
CD_FN double cd__cells_ierfc(double x) { return exp(-x * x) / sqrt(CD__CELLS_PI) - x * erfc(x); }

/* Crank 6.21 with nterms image terms (nterms < 0 counts as 0; those with n / sqrt(tau)
   > 30, where ierfc is 0, are skipped). NaN for tau < 0, 1 for tau = inf. */
CD_FN double cd_sphere_loss_short(double tau, int nterms) {
    double s = 0, r, cut;
    int n;
    if (!(tau >= 0)) return (double)NAN;
    if (tau == 0) return 0;
    if (tau == HUGE_VAL) return 1;
    r = sqrt(tau);
    cut = 30 * r + 2;
    if (cut < nterms) nterms = (int)cut;
    for (n = nterms; n >= 1; --n) s += cd__cells_ierfc(n / r);
    return 6 * r * (1 / sqrt(CD__CELLS_PI) + 2 * s) - 3 * tau;
}

/* Upper bound on what 6.21 omits after nterms image terms. NaN for tau < 0. */
CD_FN double cd_sphere_loss_short_tail(double tau, int nterms) {
    double m = (nterms > 0 ? nterms : 0) + 1.0, q;
    if (!(tau >= 0)) return (double)NAN;
    if (tau == 0) return 0;
    q = 1 - exp(-(2 * m + 1) / tau);
    return 6 * tau * sqrt(tau) * exp(-m * m / tau) / (m * m * sqrt(CD__CELLS_PI) * q);
}

/* M_t / M_inf of the sphere to absolute accuracy tol (tol >= 1e-16 is meaningful;
   <= 0 means 1e-16). NaN for tau < 0. */
CD_FN double cd_sphere_loss(double tau, double tol) {
    int n;
    if (!(tau >= 0)) return (double)NAN;
    if (tau == 0) return 0;
    if (!(tol > 0)) tol = 1e-16;
    if (tau < CD_SPHERE_SHORT_TAU) {
        for (n = 0; n < 100; ++n)
            if (cd_sphere_loss_short_tail(tau, n) < tol) break;
        return cd_sphere_loss_short(tau, n);
    }
    for (n = 1; n < 100000; ++n)
        if (cd_sphere_loss_tail(tau, n) < tol) break;
    return cd_sphere_loss_terms(tau, n);
}

/* The half time tau_1/2 = D t_1/2 / a^2: the root of 6.20 = 1/2, by Newton on 12 terms
   (their tail at tau = 0.03 is below 1e-20) from tau = 0.03. */
CD_FN double cd_sphere_half_tau(void) {
    double tau = 0.03;
    int it, n;
    for (it = 0; it < 30; ++it) {
        double f = 0, rate = 0, step;
        for (n = 12; n >= 1; --n) {
            double e = exp(-(double)n * n * CD__CELLS_PI * CD__CELLS_PI * tau);
            f += e / ((double)n * n);
            rate += e;
        }
        f = 1 - 6 / (CD__CELLS_PI * CD__CELLS_PI) * f - 0.5;
        step = f / (6 * rate); /* d(loss)/d tau = 6 sum e^{-n^2 pi^2 tau} */
        tau -= step;
        if (fabs(step) < 1e-17 * tau) break;
    }
    return tau;
}

/* Crank 6.18 at rho = r/a in [0, 1], tau = D t / a^2, with nterms terms (at tau = 0
   the series converges slowly). NaN for tau < 0 or rho outside [0, 1]. */
CD_FN double cd_sphere_profile(double rho, double tau, double c0, double c1, int nterms) {
    double sum = 0;
    int n, ex;
    if (!(tau >= 0) || !(rho >= 0 && rho <= 1)) return (double)NAN;
    for (n = cd__sphere_terms_used(tau, nterms); n >= 1; --n) {
        double e = (double)n * n * CD__CELLS_PI * CD__CELLS_PI * tau, sign = n % 2 ? -1.0 : 1.0;
        if (e > 745) continue;
        if (rho > 0) sum += sign / n * sin(n * CD__CELLS_PI * rho) * exp(-e) * 2 / (CD__CELLS_PI * rho);
        else sum += sign * 2 * exp(-e);
    }
    ex = cd__profile_exp(c0, c1, 0); /* scaled: see cd__profile_exp */
    c0 = ldexp(c0, -ex); c1 = ldexp(c1, -ex);
    return ldexp(c0 + (c1 - c0) * (1 + sum), ex);
}

#undef CD__CELLS_PI
#undef CD__CELLS_ART
#undef CD__CELLS_MAX_PLANES

#undef CD__STATUS_LIST
#undef CD__NARROW
#undef CD__REAL_MAX
#undef CD__REAL_MIN
#undef CD__EPS
#undef CD__ALIGN
#undef CD__W
#undef CD__BLOCK
#undef CD__CHUNK
#undef CD__PLANES
#undef CD__ROWS_MAGIC
#undef CD__OMP_FOR
#undef CD__FN_COLD
#undef CD__FN_DEFAULT
#undef CD__OMP
#undef CD__PI

#endif /* COALDIFF_H */

/* MIT License

   Copyright (c) 2026 the coaldiff authors

   Permission is hereby granted, free of charge, to any person obtaining a copy
   of this software and associated documentation files (the "Software"), to deal
   in the Software without restriction, including without limitation the rights
   to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
   copies of the Software, and to permit persons to whom the Software is
   furnished to do so, subject to the following conditions:

   The above copyright notice and this permission notice shall be included in
   all copies or substantial portions of the Software.

   THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
   IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
   FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
   AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
   LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
   OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
   SOFTWARE.
*/
