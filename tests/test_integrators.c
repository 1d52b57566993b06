/* test_integrators.c - coaldiff.h's integrators (explicit Euler, RKL2, backward
   Euler, Crank-Nicolson, cd_advance) against the exact semi-discrete solution.

   The reference: with periodic sides every row of the hexagonal sheet stays
   uniform, so the particle model is exactly the row system
       dC_k/dt = (2 D_p / A) (C_{k+1} - 2 C_k + C_{k-1}),  k = 1 .. N-1,
   with C_0, C_N fixed. Its exact solution in continuous time is a sum of sine
   modes, C_k(t) = S_k + sum_n a_n sin(n pi k / N) exp(-lambda_n t),
   lambda_n = (8 D_p / A) sin^2(n pi / (2N)), computed here from the formula
   (nothing of coaldiff.h is used for it). Each method's time discretisation
   error is then measured alone, and its order of convergence checked. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coaldiff.h"
#include "dem.h"
#include "cd_test_util.h"

#define PI 3.14159265358979323846

static const double C0 = HEX_SHEET_INSIDE, C_TOP = HEX_SHEET_TOP, C_BOTTOM = HEX_SHEET_BOTTOM;

/* The exact semi-discrete row concentration at time t. */
static double exact_row(int k, double t, int rows, double dp) {
    int N = rows - 1, n, j;
    double A = 2 * sqrt(3.0), sum = 0;
    double steady_k = C_BOTTOM + (C_TOP - C_BOTTOM) * k / N;
    for (n = 1; n < N; ++n) {
        double an = 0, lam = 8 * dp / A * pow(sin(n * PI / (2 * N)), 2);
        for (j = 1; j < N; ++j) an += (C0 - (C_BOTTOM + (C_TOP - C_BOTTOM) * j / (double)N)) * sin(n * PI * j / N);
        an *= 2.0 / N;
        sum += an * sin(n * PI * k / N) * exp(-lam * t);
    }
    return steady_k + sum;
}

static double max_error(const hex_sheet *sh, double t, double dp) {
    double e = 0;
    int i;
    for (i = 0; i < sh->np; ++i) {
        double d = fabs(sh->c[i] - exact_row(sh->row[i], t, sh->rows, dp));
        if (d > e) e = d;
    }
    return e;
}

/* Runs to time T in steps of T / nsteps with the method; returns the max error. */
static double run_error(cd_method m, int nsteps, double T, double *budget, int *status) {
    hex_sheet sh;
    double initial, err;
    int k, st = CD_OK;
    hex_sheet_init(&sh, 16, 3, 6.0);
    initial = held_of(&sh.s);
    for (k = 0; k < nsteps && st == CD_OK; ++k) st = cd_advance(&sh.s, m, T / nsteps);
    err = max_error(&sh, T, 6.0);
    *budget = fabs(held_of(&sh.s) + sh.s.released - initial) / initial;
    *status = st;
    hex_sheet_free(&sh);
    return err;
}

/* Each method converges to the exact semi-discrete solution at its order. */
static void test_orders(void) {
    static const struct { cd_method m; const char *name; double order; int n0; } cases[] = {
        {CD_EULER, "Euler (cd_advance sub-cycles)", 1, 4},
        {CD_RKL2, "RKL2", 2, 256},
        {CD_BACKWARD_EULER, "backward Euler", 1, 16},
        {CD_CRANK_NICOLSON, "Crank-Nicolson", 2, 128},
    };
    const double T = 20; /* about the half time of the 16-row sheet: tau ~ 0.05 */
    int c;
    for (c = 0; c < 4; ++c) {
        double e[3], budget, ratio;
        int k, st;
        for (k = 0; k < 3; ++k) {
            /* Euler via cd_advance: the requested steps are above dt_max, so it sub-cycles;
               scale its step counts so that it is in its asymptotic range too */
            int n = cases[c].n0 << (k + (cases[c].m == CD_EULER ? 6 : 0));
            e[k] = run_error(cases[c].m, n, T, &budget, &st);
            CHECK(st == CD_OK, "%s: status %s", cases[c].name, cd_status_message(st));
            CHECK(budget < 1e-11, "%s, %d steps: budget off by %.3g", cases[c].name, n, budget);
        }
        ratio = log(e[1] / e[2]) / log(2.0);
        CHECK(fabs(ratio - cases[c].order) < 0.15, "%s: observed order %.3f (errors %.3g %.3g %.3g), expected %g",
              cases[c].name, ratio, e[0], e[1], e[2], cases[c].order);
        CHECK(e[2] < 1e-2, "%s: error %.3g", cases[c].name, e[2]);
    }
}

/* Long steps: RKL2 stays stable with many stages, backward Euler reaches the
   steady state in one huge step and stays within the initial extremes. */
static void test_long_steps(void) {
    hex_sheet sh;
    double initial, lo = 1, hi = 0;
    int i, st;
    hex_sheet_init(&sh, 16, 3, 6.0);
    initial = held_of(&sh.s);
    for (st = CD_OK, i = 0; i < 20 && st == CD_OK; ++i) st = cd_step(&sh.s, CD_RKL2, 100 * sh.s.dt_max);
    CHECK(st == CD_OK, "RKL2 at 100 dt_max: %s", cd_status_message(st));
    CHECK(sh.s.last_iterations == cd_rkl2_stages(100.0, 1.0) && sh.s.last_iterations <= 20,
          "RKL2 at 100 dt_max used %d stages", sh.s.last_iterations);
    /* 20 super-steps of 100 dt_max, 19 stages each: 380 rate evaluations for 2000 Euler steps */
    CHECK(max_error(&sh, 2000 * sh.s.dt_max, 6.0) < 1e-3, "RKL2, 20 super-steps of 100 dt_max: error %.3g",
          max_error(&sh, 2000 * sh.s.dt_max, 6.0));
    CHECK(fabs(held_of(&sh.s) + sh.s.released - initial) < 1e-13 * initial, "RKL2 budget");
    hex_sheet_free(&sh);

    hex_sheet_init(&sh, 16, 3, 6.0);
    initial = held_of(&sh.s);
    st = cd_step(&sh.s, CD_BACKWARD_EULER, 1e6 * sh.s.dt_max);
    CHECK(st == CD_OK, "backward Euler at 1e6 dt_max: %s", cd_status_message(st));
    for (i = 0; i < sh.np; ++i) {
        double steady = C_BOTTOM + (C_TOP - C_BOTTOM) * sh.row[i] / 15.0;
        if (sh.c[i] < lo) lo = sh.c[i];
        if (sh.c[i] > hi) hi = sh.c[i];
        if (fabs(sh.c[i] - steady) > 1e-4) break;
    }
    CHECK(i == sh.np, "backward Euler, one step of 1e6 dt_max: not the linear steady state at particle %d", i);
    CHECK(lo >= C_BOTTOM - 1e-12 && hi <= C0 + 1e-12, "backward Euler left [%g, %g]", lo, hi);
    CHECK(fabs(held_of(&sh.s) + sh.s.released - initial) < 1e-10 * initial, "backward Euler budget %.3g",
          fabs(held_of(&sh.s) + sh.s.released - initial) / initial);
    hex_sheet_free(&sh);

    /* Crank-Nicolson stays within the extremes up to 2 dt_max (its positivity limit) */
    hex_sheet_init(&sh, 16, 3, 6.0);
    lo = 1; hi = 0;
    for (st = CD_OK, i = 0; i < 200 && st == CD_OK; ++i) st = cd_step(&sh.s, CD_CRANK_NICOLSON, 2 * sh.s.dt_max);
    for (i = 0; i < sh.np; ++i) {
        if (sh.c[i] < lo) lo = sh.c[i];
        if (sh.c[i] > hi) hi = sh.c[i];
    }
    CHECK(st == CD_OK && lo >= C_BOTTOM - 1e-12 && hi <= C0 + 1e-12, "Crank-Nicolson at 2 dt_max left [%g, %g]", lo, hi);
    hex_sheet_free(&sh);
}

/* cd_advance with Euler is exactly the same as the sub-steps by hand. */
static void test_advance_subcycles(void) {
    hex_sheet a, b;
    double h;
    int i, k, st, same = 1;
    hex_sheet_init(&a, 16, 3, 6.0);
    hex_sheet_init(&b, 16, 3, 6.0);
    st = cd_advance(&a.s, CD_EULER, 10.5 * a.s.dt_max);
    CHECK(st == CD_OK && a.s.last_iterations == 11, "cd_advance: %s, %d sub-steps", cd_status_message(st),
          a.s.last_iterations);
    h = 10.5 * b.s.dt_max / 11;
    for (k = 0; k < 11; ++k) cd_step_euler(&b.s, h);
    for (i = 0; i < a.np; ++i) same &= a.c[i] == b.c[i];
    CHECK(same && a.s.released == b.s.released, "cd_advance differs from 11 steps by hand");
    hex_sheet_free(&a);
    hex_sheet_free(&b);
}

/* A solve that cannot converge reports it and changes nothing. */
static void test_no_convergence(void) {
    hex_sheet sh;
    double *copy, released;
    int st;
    hex_sheet_init(&sh, 16, 3, 6.0);
    copy = malloc(sizeof(double) * sh.np);
    memcpy(copy, sh.c, sizeof(double) * sh.np);
    released = sh.s.released;
    sh.s.cg_max_iter = 1;
    st = cd_step(&sh.s, CD_BACKWARD_EULER, 50 * sh.s.dt_max);
    CHECK(st == CD_ERR_NO_CONVERGENCE, "1 CG iteration: %s", cd_status_message(st));
    CHECK(memcmp(copy, sh.c, sizeof(double) * sh.np) == 0 && sh.s.released == released,
          "a failed implicit step changed the state");
    CHECK(cd_step(&sh.s, (cd_method)42, 1.0) == CD_ERR_BAD_METHOD, "unknown method");
    CHECK(cd_step(&sh.s, CD_RKL2, -1.0) == CD_ERR_INVALID_ARGUMENT, "negative dt");
    free(copy);
    hex_sheet_free(&sh);
}

/* Exposed particles (environment exchange) in the implicit and RKL2 steps:
   the budget closes, and the exact decay of a single exposed particle,
   m dc/dt = k (c_env - c), is reproduced at each method's order. */
static void test_exposed(void) {
    static const cd_method ms[3] = {CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
    double c[1], m = 2, k = 3, c_env = 0.25, work[64];
    unsigned char role = CD_EXPOSED;
    int j;
    for (j = 0; j < 3; ++j) {
        cd_system s = cd_default_system();
        double dt = 0.1, exact, initial;
        int n, st = CD_OK;
        c[0] = 1;
        s.p.n = 1; s.p.c = c; s.p.measure = &m; s.p.role = &role; s.p.k_env = &k; s.p.c_env = &c_env;
        s.work = work; s.work_bytes = sizeof work;
        cd_prepare(&s);
        initial = m * c[0];
        for (n = 0; n < 100 && st == CD_OK; ++n) st = cd_step(&s, ms[j], dt);
        exact = c_env + (1 - c_env) * exp(-k / m * 10);
        CHECK(st == CD_OK, "method %d: %s", j, cd_status_message(st));
        CHECK(fabs(c[0] - exact) < (j == 1 ? 5e-3 : 1e-4), "method %d: c = %.10f, exact %.10f", j, c[0], exact);
        CHECK(fabs(m * c[0] + s.released - initial) < 1e-12, "method %d: budget %.3g", j,
              m * c[0] + s.released - initial);
    }
}

/* Extreme coefficients with the implicit step: finite and bounded. */
static void test_extremes(void) {
    static const double dps[4] = {1e-9, 1e-3, 1e3, 1e9};
    int k;
    for (k = 0; k < 4; ++k) {
        hex_sheet sh;
        double lo = 1, hi = 0;
        int i, st;
        hex_sheet_init(&sh, 16, 3, dps[k]);
        st = cd_step(&sh.s, CD_BACKWARD_EULER, 1.0);
        for (i = 0; i < sh.np; ++i) {
            if (!(sh.c[i] >= lo)) lo = sh.c[i];
            if (!(sh.c[i] <= hi)) hi = sh.c[i];
        }
        CHECK(st == CD_OK && lo >= C_BOTTOM - 1e-9 && hi <= C0 + 1e-9, "D_p %g: %s, c in [%g, %g]", dps[k],
              cd_status_message(st), lo, hi);
        hex_sheet_free(&sh);
    }
}

/* released_each: every method's per-particle release sums to s.released (the
   implicit ones to the CG tolerance), is
   0 for free particles, and for exposed ones matches the release computed
   here from the concentrations before and after each step (Euler: dt k (c_old
   - c_env); the theta methods: dt k (theta c_new + (1 - theta) c_old - c_env);
   RKL2 against Euler at a hundredth of its step, to their time errors). */
static const cd_method METHODS[4] = {CD_EULER, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
static const char *const METHOD_NAMES[4] = {"euler", "rkl2", "backward-euler", "crank-nicolson"};

static void test_released_each(void) {
    static const double mult[4] = {0.9, 5, 5, 5};
    int m;
    for (m = 0; m < 4; ++m) {
        hex_sheet sh;
        double *each, *kenv, *cenv, *own, *cold, sum = 0, worst = 0, scale = 0;
        int i, k, st = CD_OK, free_zero = 1;
        unsigned char *role;
        hex_sheet_init(&sh, 12, 8, 1.0);
        each = calloc(sh.np, sizeof *each); own = calloc(sh.np, sizeof *own);
        kenv = calloc(sh.np, sizeof *kenv); cenv = calloc(sh.np, sizeof *cenv);
        cold = malloc(sizeof(double) * sh.np); role = sh.role;
        for (i = 0; i < sh.np; ++i)
            if (sh.row[i] == 5 || sh.row[i] == 8) { role[i] = CD_EXPOSED; kenv[i] = 0.5 + 0.1 * (i % 3); cenv[i] = 0.05 * (i % 4); }
        sh.s.p.k_env = kenv; sh.s.p.c_env = cenv; sh.s.p.released_each = each;
        cd_prepare(&sh.s);
        for (k = 0; k < 20 && st == CD_OK; ++k) {
            double dt = mult[m] * sh.s.dt_max, th = METHODS[m] == CD_BACKWARD_EULER ? 1 : METHODS[m] == CD_EULER ? 0 : 0.5;
            memcpy(cold, sh.c, sizeof(double) * sh.np);
            st = cd_step(&sh.s, METHODS[m], dt);
            for (i = 0; i < sh.np; ++i)
                if (role[i] == CD_EXPOSED) own[i] += dt * kenv[i] * (th * sh.c[i] + (1 - th) * cold[i] - cenv[i]);
        }
        CHECK(st == CD_OK, "%s: %s", METHOD_NAMES[m], cd_status_message(st));
        if (METHODS[m] == CD_RKL2) { /* RKL2's own: against Euler at 1/100 of its step */
            hex_sheet ref;
            double dt = mult[m] * sh.s.dt_max / 100;
            hex_sheet_init(&ref, 12, 8, 1.0);
            for (i = 0; i < sh.np; ++i) { ref.role[i] = role[i]; own[i] = 0; }
            ref.s.p.k_env = kenv; ref.s.p.c_env = cenv; ref.s.p.released_each = own;
            cd_prepare(&ref.s);
            for (k = 0; k < 2000 && st == CD_OK; ++k) st = cd_step(&ref.s, CD_EULER, dt);
            hex_sheet_free(&ref);
        }
        for (i = 0; i < sh.np; ++i) {
            sum += each[i];
            if (role[i] == CD_FREE && each[i] != 0) free_zero = 0;
            if (role[i] == CD_EXPOSED) {
                if (fabs(each[i] - own[i]) > worst) worst = fabs(each[i] - own[i]);
                if (fabs(own[i]) > scale) scale = fabs(own[i]);
            }
        }
        /* Euler and RKL2 book the parts themselves; the implicit steps book the
           fall of the amount held, which the parts (fluxes) meet to the CG
           tolerance (cg_tol 1e-12) */
        CHECK(fabs(sum - sh.s.released) <= (m < 2 ? 1e-13 : 10 * sh.s.cg_tol) * fabs(sh.s.released),
              "%s: sum %.17g, released %.17g", METHOD_NAMES[m], sum, sh.s.released);
        CHECK(free_zero, "%s: a free particle released something", METHOD_NAMES[m]);
        CHECK(worst <= (METHODS[m] == CD_RKL2 ? 5e-4 : 1e-13) * scale, "%s: exposed release off by %.3g of %.3g",
              METHOD_NAMES[m], worst, scale);
        printf("released_each %s: sum - released %.2g, exposed vs own %.2g of %.3g\n", METHOD_NAMES[m],
               sum - sh.s.released, worst, scale);
        free(each); free(own); free(kenv); free(cenv); free(cold);
        hex_sheet_free(&sh);
    }
}

int main(void) {
    RUN(test_orders);
    RUN(test_long_steps);
    RUN(test_advance_subcycles);
    RUN(test_no_convergence);
    RUN(test_exposed);
    RUN(test_extremes);
    RUN(test_released_each);
    return check_summary();
}
