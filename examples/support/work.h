/* work.h - the work of a diffusion run, estimated before it starts.
 *
 * Part of the coaldiff example support code. C99 and C++11. Include it
 * after coaldiff.h (it reads cd_method and cd_rkl2_stages).
 *
 *   double sup_step_passes(cd_method m, double dt, double dt_max, double cg_tol)
 *       passes over the particles and links that one cd_advance(m, dt)
 *       costs: Euler its sub-steps ceil(dt / dt_max), RKL2 its stages
 *       (cd_rkl2_stages), the implicit methods 5 (set-up and final passes)
 *       plus the conjugate-gradient bound ceil(sqrt(kappa) ln(2 sqrt(kappa)
 *       / cg_tol) / 2) with kappa <= 1 + 2 theta dt / dt_max (the Jacobi-
 *       preconditioned matrix's condition by Gershgorin: an upper bound).
 *       HUGE_VAL when dt or dt_max is not usable.
 *   double sup_budget_bound(passes, n)
 *       the round-off bound on |held + released - initial| / initial
 *       after a double-precision run of n particles whose concentrations
 *       were rewritten `passes` times (Euler steps, RKL2 stages, implicit
 *       steps): 4 eps (passes + n / 2), below.
 *   int sup_work_refused(program, what, work, limit, force)
 *       1 after one sentence on stderr when work > limit and !force:
 *       "PROGRAM: WHAT needs about W particle-passes, above the limit of L
 *       (...); give --force to run it anyway"; else 0. WHAT names the
 *       options that set the work, with their values.
 *
 * A particle-pass is one particle's update in one Euler step, RKL2 stage
 * or conjugate-gradient iteration; a core does some 1e8 of them a second.
 */
#ifndef SUP_WORK_H
#define SUP_WORK_H

#include <float.h>
#include <math.h>
#include <stdio.h>

static inline double sup_step_passes(cd_method m, double dt, double dt_max, double cg_tol)
{
    double theta, kappa;
    if (!(dt >= 0) || !(dt < HUGE_VAL) || !(dt_max > 0)) return HUGE_VAL;
    switch (m) {
    case CD_EULER: return ceil(dt / dt_max * (1 - 1e-12));
    case CD_RKL2: {
        int stages = cd_rkl2_stages(dt, dt_max);
        return stages > 0 ? (double)stages : HUGE_VAL;
    }
    case CD_BACKWARD_EULER: case CD_CRANK_NICOLSON:
        if (!(cg_tol > 0 && cg_tol < 1)) return HUGE_VAL;
        theta = m == CD_BACKWARD_EULER ? 1.0 : 0.5;
        kappa = 1 + 2 * theta * dt / dt_max;
        return 5 + ceil(0.5 * sqrt(kappa) * log(2 * sqrt(kappa) / cg_tol));
    default: return HUGE_VAL;
    }
}

/* Every method books in double what its updates move, so the budget closes
 * to round-off: a pass that rewrites the concentrations rounds each by at
 * most eps/2 of itself, eps/2 of the amount held in all, and its booking as
 * much again; reading held back sums n terms (n eps/2 at most). The bound is
 * 4 times that. */
static inline double sup_budget_bound(double passes, int n)
{
    return 4 * DBL_EPSILON * (passes + 0.5 * n);
}

static inline int sup_work_refused(const char *program, const char *what, double work, double limit,
                                   int force)
{
    if (force || work <= limit) return 0;
    fprintf(stderr,
            "%s: %s needs about %.3g particle-passes, above the limit of %.3g (about %.0f minutes "
            "at 1e8 a second); give --force to run it anyway\n",
            program, what, work, limit, limit / 1e8 / 60);
    return 1;
}

#endif /* SUP_WORK_H */
