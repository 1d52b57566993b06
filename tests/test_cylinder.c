/* test_cylinder.c - tests of Crank's cylinder (cd_cylinder_*, cd_bessel_*), with GSL
   as the independent reference.

   References used (none is a number taken from the code's own output):
     - gsl_sf_bessel_J0 / J1 on a dense grid, gsl_sf_bessel_zero_J0 for the roots;
     - Crank 5.52 re-implemented here with GSL's roots (the "GSL series");
     - a finite-volume method-of-lines solution of c_t = c_rr + c_r / r on [0,1],
       c(1) = 0, c = 1 at t = 0, integrated with gsl_odeiv2 (msbdf, tol 1e-12) on
       50, 100, 200 and 400 intervals and Richardson-extrapolated (h^2, h^4, h^6);
     - Crank 5.23 typed in; gsl_root_fsolver_brent for the half time;
       gsl_integration_qag for the integral of the profile;
     - for the particle model on a disc cut from dem.h's hexagonal packing: its own
       budget, its 6-fold symmetry, and its convergence to cd_cylinder_loss with R.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I. tests/test_cylinder.c \
              -lgsl -lgslcblas -lm */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_roots.h>
#include <gsl/gsl_sf_bessel.h>

#include "coaldiff.h"
#include "dem.h"
#include "check.h"

/* ======================================================================== */
/* GSL references                                                             */
/* ======================================================================== */

/* The first NZ roots of J0: raw_gsl[n-1] = gsl_sf_bessel_zero_J0(n) (relative errors
   up to 1.8e-15 at n = 5, measured with mpmath), and alpha_gsl[n-1] = that root
   polished by one Newton step on gsl_sf_bessel_J0 / J1 (GSL only). With NZ = 20000
   the GSL series below is complete to < 1e-23 for every tau >= 1e-8 (tail bound). */
#define NZ 20000
static double *alpha_gsl, *raw_gsl;

static void gsl_zeros_init(void) {
    int n;
    alpha_gsl = malloc(sizeof(double) * NZ);
    raw_gsl = malloc(sizeof(double) * NZ);
    for (n = 1; n <= NZ; ++n) {
        double a = gsl_sf_bessel_zero_J0((unsigned)n);
        raw_gsl[n - 1] = a;
        alpha_gsl[n - 1] = a + gsl_sf_bessel_J0(a) / gsl_sf_bessel_J1(a);
    }
}

/* Crank 5.52 with GSL's roots: the terms after nterms are omitted (smallest first). */
static double ref_omitted(double tau, int nterms) {
    double s = 0;
    int n;
    for (n = NZ; n > nterms; --n) {
        double a = alpha_gsl[n - 1];
        if (a * a * tau < 800) s += 4 / (a * a) * exp(-a * a * tau);
    }
    return s;
}
static double ref_loss(double tau) { return 1 - ref_omitted(tau, 0); }
static double ref_loss_terms(double tau, int nterms) {
    return ref_omitted(tau, nterms) - ref_omitted(tau, 0) + 1;
}

/* ======================================================================== */
/* method of lines                                                            */
/* ======================================================================== */

/* Nodes r_i = i h, h = 1/m, unknowns c_0..c_{m-1}, c_m = 0. Finite volumes:
     i = 0:  c_0' = 4 (c_1 - c_0) / h^2          (the cell [0, h/2], area h^2/8)
     i >= 1: c_i' = [(i+1/2)(c_{i+1} - c_i) - (i-1/2)(c_i - c_{i-1})] / (i h^2).
   The symmetric stencil and the trapezoid rule for 2 int c r dr have error
   expansions in even powers of h (measured: the errors fall by 4.00 per halving). */
typedef struct mol_grid { int m; double h; } mol_grid;

static int mol_rhs(double t, const double y[], double f[], void *params) {
    const mol_grid *g = params;
    int i, m = g->m;
    double ih2 = 1 / (g->h * g->h);
    (void)t;
    f[0] = 4 * (y[1] - y[0]) * ih2;
    for (i = 1; i < m; ++i) {
        double up = i + 1 < m ? y[i + 1] : 0;
        f[i] = ((i + 0.5) * (up - y[i]) - (i - 0.5) * (y[i] - y[i - 1])) * ih2 / i;
    }
    return GSL_SUCCESS;
}

static int mol_jac(double t, const double y[], double *dfdy, double dfdt[], void *params) {
    const mol_grid *g = params;
    int i, m = g->m;
    double ih2 = 1 / (g->h * g->h);
    (void)t; (void)y;
    memset(dfdy, 0, sizeof(double) * (size_t)m * (size_t)m);
    dfdy[0] = -4 * ih2;
    dfdy[1] = 4 * ih2;
    dfdt[0] = 0;
    for (i = 1; i < m; ++i) {
        dfdy[i * m + i - 1] = (i - 0.5) * ih2 / i;
        dfdy[i * m + i] = -2 * ih2;
        if (i + 1 < m) dfdy[i * m + i + 1] = (i + 0.5) * ih2 / i;
        dfdt[i] = 0;
    }
    return GSL_SUCCESS;
}

#define MOL_NTAU 5
#define MOL_NRHO 8
static const double mol_taus[MOL_NTAU] = {0.01, 0.03, 0.05, 0.1, 0.3};
static const double mol_rhos[MOL_NRHO] = {0, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.96}; /* multiples of 1/50 */

/* Solves on m intervals; loss[k] = 1 - 2 int c r dr at mol_taus[k], prof[k][j] =
   c(mol_rhos[j], mol_taus[k]). Returns the odeiv2 status. */
static int mol_solve(int m, double loss[MOL_NTAU], double prof[MOL_NTAU][MOL_NRHO]) {
    mol_grid g;
    gsl_odeiv2_system sys;
    gsl_odeiv2_driver *d;
    double *y = malloc(sizeof(double) * (size_t)m), t = 0;
    int i, k, st = GSL_SUCCESS;
    g.m = m;
    g.h = 1.0 / m;
    for (i = 0; i < m; ++i) y[i] = 1;
    sys.function = mol_rhs; sys.jacobian = mol_jac; sys.dimension = (size_t)m; sys.params = &g;
    d = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_msbdf, 1e-10, 1e-12, 1e-12);
    for (k = 0; k < MOL_NTAU && st == GSL_SUCCESS; ++k) {
        double s = 0;
        st = gsl_odeiv2_driver_apply(d, &t, mol_taus[k], y);
        for (i = 1; i < m; ++i) s += i * y[i]; /* trapezoid: c r = 0 at both ends */
        loss[k] = 1 - 2 * g.h * g.h * s;
        for (i = 0; i < MOL_NRHO; ++i) {
            int node = (int)(mol_rhos[i] * m + 0.5);
            prof[k][i] = node < m ? y[node] : 0;
        }
    }
    gsl_odeiv2_driver_free(d);
    free(y);
    return st;
}

/* Richardson on values at h, h/2, h/4, h/8 with errors a h^2 + b h^4 + c h^6 + ...:
   returns the h^6-free value, and in *change its distance to the best h^4-free one. */
static double richardson(const double v[4], double *change) {
    double r1[3], r2[2], r3;
    int i;
    for (i = 0; i < 3; ++i) r1[i] = (4 * v[i + 1] - v[i]) / 3;
    for (i = 0; i < 2; ++i) r2[i] = (16 * r1[i + 1] - r1[i]) / 15;
    r3 = (64 * r2[1] - r2[0]) / 63;
    *change = fabs(r3 - r2[1]);
    return r3;
}

/* ======================================================================== */
/* tests                                                                      */
/* ======================================================================== */

/* Criterion for J0, J1 against GSL: |mine - gsl| <= 1e-12 |gsl| (relative) or
   |mine - gsl| <= 1e-15 (absolute: near the zeros, where no relative bound is possible;
   this is the header's claim, tighter than 1e-14). */
static int bessel_ok(double mine, double gsl, double *worst_abs) {
    double d = fabs(mine - gsl);
    if (d > *worst_abs) *worst_abs = d;
    return d <= 1e-12 * fabs(gsl) || d <= 1e-15;
}

static void test_bessel_values(void) {
    double wa0 = 0, wa1 = 0, wr = 0;
    int i, bad0 = 0, bad1 = 0;
    /* dense grid: [0, 1000] step 1e-3 (the switches at 1 and 17 included), then to 3200 */
    for (i = 0; i <= 1000000; ++i) {
        double x = i * 1e-3, a = cd_bessel_j0(x), b = cd_bessel_j1(x);
        double g0 = gsl_sf_bessel_J0(x), g1 = gsl_sf_bessel_J1(x), amp = x > 1 ? sqrt(2 / (M_PI * x)) : 1;
        bad0 += !bessel_ok(a, g0, &wa0);
        bad1 += !bessel_ok(b, g1, &wa1);
        if (fabs(g0) > 0.1 * amp && fabs(a - g0) > wr * fabs(g0)) wr = fabs(a - g0) / fabs(g0);
        if (fabs(g1) > 0.1 * amp && fabs(b - g1) > wr * fabs(g1)) wr = fabs(b - g1) / fabs(g1);
    }
    CHECK(bad0 == 0, "J0 vs GSL on [0,1000] (1e6 points): %d off, worst |diff| %.3g", bad0, wa0);
    CHECK(bad1 == 0, "J1 vs GSL on [0,1000] (1e6 points): %d off, worst |diff| %.3g", bad1, wa1);
    CHECK(wr < 1e-13, "relative error where |J| > 0.1 sqrt(2/(pi x)): %.3g", wr);
    printf("  J0, J1 vs GSL on [0,1000]: max |diff| %.2g, %.2g; max rel (|J| > 0.1 amplitude) %.2g\n",
           wa0, wa1, wr);
    bad0 = bad1 = 0;
    for (i = 0; i <= 220000; ++i) {
        double x = 1000 + i * 1e-2;
        bad0 += !bessel_ok(cd_bessel_j0(x), gsl_sf_bessel_J0(x), &wa0);
        bad1 += !bessel_ok(cd_bessel_j1(x), gsl_sf_bessel_J1(x), &wa1);
    }
    CHECK(bad0 == 0 && bad1 == 0, "J0, J1 vs GSL on [1000,3200]: %d, %d off", bad0, bad1);
    /* at GSL's roots (raw and polished) both agree with GSL; at the code's roots J0 is
       as small as a double root allows: |J0| <= |J1| ulp(root) / 2 + 1e-16 */
    bad0 = 0;
    for (i = 0; i < 1000; ++i) {
        double x = raw_gsl[i], y = alpha_gsl[i], z = cd_bessel_j0_zero(i + 1);
        bad0 += !bessel_ok(cd_bessel_j0(x), gsl_sf_bessel_J0(x), &wa0);
        bad0 += !bessel_ok(cd_bessel_j1(x), gsl_sf_bessel_J1(x), &wa1);
        bad0 += !bessel_ok(cd_bessel_j0(y), gsl_sf_bessel_J0(y), &wa0);
        bad0 += !(fabs(gsl_sf_bessel_J0(z)) <= fabs(gsl_sf_bessel_J1(z)) * (nextafter(z, 4000) - z) / 2 + 1e-16);
    }
    CHECK(bad0 == 0, "J0, J1 vs GSL at GSL's first 1000 roots, J0 at the code's: %d off", bad0);
    /* the method switches: continuity across x = 1 and 17 */
    {
        const double sw[2] = {1, 17};
        for (i = 0; i < 2; ++i) {
            double lo = nextafter(sw[i], 0), hi = sw[i];
            CHECK_NEAR(cd_bessel_j0(lo), cd_bessel_j0(hi), 1e-15, "J0 continuous at a switch");
            CHECK_NEAR(cd_bessel_j1(lo), cd_bessel_j1(hi), 1e-15, "J1 continuous at a switch");
            CHECK_NEAR(cd_bessel_j0(lo), gsl_sf_bessel_J0(lo), 1e-15, "J0 just below a switch");
            CHECK_NEAR(cd_bessel_j1(lo), gsl_sf_bessel_J1(lo), 1e-15, "J1 just below a switch");
        }
    }
    /* symmetry, special values, tiny and huge arguments */
    bad0 = 0;
    for (i = 1; i < 2000; ++i) {
        double x = i * 0.737;
        bad0 += cd_bessel_j0(-x) != cd_bessel_j0(x) || cd_bessel_j1(-x) != -cd_bessel_j1(x);
    }
    CHECK(bad0 == 0, "J0 even, J1 odd: %d off", bad0);
    CHECK(cd_bessel_j0(0) == 1 && cd_bessel_j1(0) == 0, "J0(0) = 1, J1(0) = 0");
    CHECK_REL(cd_bessel_j1(1e-300), 0.5e-300, 1e-15, "J1(1e-300) = 5e-301");
    CHECK_REL(cd_bessel_j0(1e-5), gsl_sf_bessel_J0(1e-5), 1e-15, "J0(1e-5)");
    CHECK(isnan(cd_bessel_j0(NAN)) && isnan(cd_bessel_j1(NAN)), "NaN in, NaN out");
    CHECK(cd_bessel_j0(INFINITY) == 0 && cd_bessel_j1(-INFINITY) == 0, "J(+-inf) = 0");
    CHECK(bessel_ok(cd_bessel_j0(1e6 + 0.3), gsl_sf_bessel_J0(1e6 + 0.3), &wa0) &&
              bessel_ok(cd_bessel_j1(1e6 + 0.3), gsl_sf_bessel_J1(1e6 + 0.3), &wa1),
          "J0, J1 at 1e6");
}

static void test_bessel_zeros(void) {
    double worst = 0, *mine = malloc(sizeof(double) * NZ);
    int n, bad = 0, worst_n = 0, below = 0, order = 0;
    for (n = 1; n <= 1000; ++n) {
        double a = cd_bessel_j0_zero(n), g = raw_gsl[n - 1], e = fabs(a - g) / g;
        if (e > worst) { worst = e; worst_n = n; }
        bad += !(e <= 1e-12);
    }
    CHECK(bad == 0, "roots n = 1..1000 vs gsl_sf_bessel_zero_J0: %d off, worst rel %.3g at n = %d",
          bad, worst, worst_n);
    printf("  roots n <= 1000 vs GSL: max rel %.2g (n = %d)", worst, worst_n);
    for (worst = 0, n = 1; n <= 1000; ++n) {
        double e = fabs(cd_bessel_j0_zero(n) - alpha_gsl[n - 1]) / alpha_gsl[n - 1];
        if (e > worst) worst = e;
    }
    printf("; vs GSL's polished by Newton: %.2g\n", worst);
    CHECK(worst <= 2.3e-16, "roots vs GSL's polished ones: max rel %.3g", worst);
    CHECK(cd_bessel_j0_zeros(NZ, mine) == 0, "cd_bessel_j0_zeros(20000) returns 0");
    bad = 0;
    for (n = 1; n <= NZ; ++n) {
        double b = (n - 0.25) * M_PI;
        bad += !(fabs(mine[n - 1] - raw_gsl[n - 1]) <= 1e-12 * raw_gsl[n - 1]);
        bad += n <= 1000 && mine[n - 1] != cd_bessel_j0_zero(n);
        below += !(raw_gsl[n - 1] > b && mine[n - 1] > b);        /* the tail bound's premise */
        order += n > 1 && !(mine[n - 1] - mine[n - 2] < M_PI && mine[n - 1] > mine[n - 2]);
    }
    CHECK(bad == 0, "cd_bessel_j0_zeros vs GSL (n <= 20000) and vs cd_bessel_j0_zero: %d off", bad);
    CHECK(below == 0, "alpha_n > (n - 1/4) pi for n <= 20000: %d violations", below);
    CHECK(order == 0, "roots increase, spacing < pi (Sturm): %d violations", order);
    CHECK_NEAR(cd_bessel_j0_zero(1), 2.404825557695772768621631879, 4.5e-16, "j_{0,1} (DLMF 10.21)");
    CHECK(cd_bessel_j0_zero(0) == 0 && cd_bessel_j0_zero(-3) == 0, "n < 1 (no such root) gives 0");
    CHECK(cd_bessel_j0_zeros(0, NULL) == 0, "zeros(0, NULL) = 0");
    CHECK(cd_bessel_j0_zeros(-1, mine) == -1 && cd_bessel_j0_zeros(3, NULL) == -1,
          "zeros(-1), zeros(3, NULL) = -1 (CD_ERR_INVALID_ARGUMENT)");
    free(mine);
}

/* (i) the loss and the profile against the method of lines. */
static void test_mol(void) {
    static const int ms[4] = {50, 100, 200, 400};
    double loss[4][MOL_NTAU], prof[4][MOL_NTAU][MOL_NRHO];
    int k, j, l, st = 0;
    for (l = 0; l < 4; ++l) st |= mol_solve(ms[l], loss[l], prof[l]);
    CHECK(st == GSL_SUCCESS, "odeiv2 status %d", st);
    for (k = 0; k < MOL_NTAU; ++k) {
        double v[4], change, ref, mine = cd_cylinder_loss(mol_taus[k], 1e-14);
        for (l = 0; l < 4; ++l) v[l] = loss[l][k];
        ref = richardson(v, &change);
        CHECK(change < 1e-7, "MOL loss at tau %g: Richardson converged (last change %.3g)",
              mol_taus[k], change);
        CHECK(fabs(mine - ref) < 1e-6, "tau %g: cd_cylinder_loss %.12f vs MOL %.12f", mol_taus[k], mine, ref);
        CHECK(fabs(mine - ref) < 1e-9, "tau %g: in fact to 1e-9: diff %.3g", mol_taus[k], mine - ref);
        CHECK_NEAR(cd_cylinder_loss_terms(mol_taus[k], 200), ref, 1e-6, "loss_terms(200) vs MOL");
        printf("  tau %-5g loss %.12f  MOL %.12f  diff %.1e  (400 intervals alone: %.1e)\n",
               mol_taus[k], mine, ref, mine - ref, mine - v[3]);
    }
    /* the profile at tau = 0.05 (k = 2), C0 = 1, C1 = 0 and mapped to C0 = 0.2, C1 = 0.9 */
    k = 2;
    for (j = 0; j < MOL_NRHO; ++j) {
        double v[4], change, ref, rho = mol_rhos[j];
        for (l = 0; l < 4; ++l) v[l] = prof[l][k][j];
        ref = richardson(v, &change);
        CHECK(change < 1e-7, "MOL profile at rho %g: Richardson converged (%.3g)", rho, change);
        CHECK_NEAR(cd_cylinder_profile(rho, 0.05, 1, 0, 200), ref, 1e-6, "profile vs MOL, tau 0.05");
        CHECK_NEAR(cd_cylinder_profile(rho, 0.05, 0.2, 0.9, 200), 0.9 + (0.2 - 0.9) * ref, 1e-6,
                   "profile (C0 0.2, C1 0.9) vs MOL, tau 0.05");
        if (j % 3 == 0)
            printf("  tau 0.05 rho %-4g profile %.12f  MOL %.12f  diff %.1e\n", rho,
                   cd_cylinder_profile(rho, 0.05, 1, 0, 200), ref, cd_cylinder_profile(rho, 0.05, 1, 0, 200) - ref);
    }
}

/* (ii) the short-time series against 5.52 where both hold. */
static void test_short(void) {
    int i, K, bad = 0, bad_est = 0, bad_sign = 0;
    double worst = 0, worst_ratio = 0;
    /* Crank 5.23, typed in */
    for (i = 0; i < 5; ++i) {
        double tau = 1e-4 * pow(10.0, i * 0.5), r = sqrt(tau);
        double crank = 4 / sqrt(M_PI) * r - tau - tau * r / (3 * sqrt(M_PI));
        CHECK_NEAR(cd_cylinder_loss_short(tau, 3), crank, 1e-16, "nterms = 3 is Crank 5.23");
        CHECK_NEAR(cd_cylinder_loss_short(tau, 4), crank - tau * tau / 8, 1e-16, "4th term -tau^2/8");
        CHECK_NEAR(cd_cylinder_loss_short(tau, 5), crank - tau * tau / 8 - 5 * tau * tau * r / (24 * sqrt(M_PI)),
                   1e-16, "5th term -5 tau^(5/2)/(24 sqrt pi)");
    }
    /* tau in [1e-6, 0.01]: 40 terms agree with the GSL series to 1e-15; for every K the
       error is negative and below 2 x the first omitted term (the header's estimate) */
    for (i = 0; i <= 40; ++i) {
        double tau = 1e-6 * pow(1e4, i / 40.0), ref = ref_loss(tau);
        double e = fabs(cd_cylinder_loss_short(tau, 40) - ref);
        if (e > worst) worst = e;
        bad += !(e < 5e-16);
        for (K = 1; K < 40; ++K) {
            double sK = cd_cylinder_loss_short(tau, K), next = cd_cylinder_loss_short(tau, K + 1) - sK;
            double err = ref - sK;
            if (fabs(err) > 1e-14 && fabs(err / next) > worst_ratio) worst_ratio = fabs(err / next);
            bad_est += !(fabs(err) <= 2 * fabs(next) + 5e-16);
            bad_sign += K >= 2 && !(err <= 5e-16);
        }
    }
    CHECK(bad == 0, "short(tau, 40) vs GSL series, tau in [1e-6, 0.01] to 5e-16: %d off, worst %.3g", bad, worst);
    CHECK(bad_est == 0, "|error| <= 2 x first omitted term: %d of 1599 off (worst ratio %.3f)", bad_est,
          worst_ratio);
    CHECK(bad_sign == 0, "error has the sign of the omitted terms: %d off", bad_sign);
    printf("  short(tau, 40) vs series on [1e-6, 0.01]: max |diff| %.2g; error / first omitted term <= %.2f\n",
           worst, worst_ratio);
    /* the accuracy of Crank's three terms */
    {
        const double taus[3] = {1e-4, 1e-3, 1e-2}, lim[3] = {1.3e-9, 1.3e-7, 1.4e-5};
        for (i = 0; i < 3; ++i) {
            double e = fabs(cd_cylinder_loss_short(taus[i], 3) - ref_loss(taus[i]));
            CHECK(e < lim[i], "Crank 5.23 (3 terms) at tau %g: error %.3g < %.2g", taus[i], e, lim[i]);
            printf("  Crank's 3 terms at tau %g: error %.2g\n", taus[i], e);
        }
    }
    CHECK(cd_cylinder_loss_short(0.001, 0) == 0 && cd_cylinder_loss_short(0, 10) == 0, "short: 0 terms, tau 0");
    CHECK(cd_cylinder_loss_short(0.001, 1000) == cd_cylinder_loss_short(0.001, CD_CYLINDER_SHORT_MAX),
          "nterms above the maximum is clamped");
}

/* (iii) the tail bound is an upper bound of the omitted terms (GSL roots). */
static void test_tail(void) {
    static const double taus[10] = {0, 1e-6, 1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3, 1, 3};
    static const int ns[9] = {0, 1, 2, 3, 5, 10, 50, 200, 1000};
    int i, j, bad = 0, bad_terms = 0;
    double worst_ratio = 0;
    for (i = 0; i < 10; ++i)
        for (j = 0; j < 9; ++j) {
            double tau = taus[i], omitted, bound = cd_cylinder_loss_tail(tau, ns[j]);
            int n;
            if (tau > 0) omitted = ref_omitted(tau, ns[j]);
            else { /* sum_n 4/alpha_n^2 = 1 exactly: the omitted part is 1 - the first N */
                omitted = 1;
                for (n = ns[j]; n >= 1; --n) omitted -= 4 / (alpha_gsl[n - 1] * alpha_gsl[n - 1]);
            }
            bad += !(bound >= omitted);
            if (omitted > 1e-280 && bound / omitted > worst_ratio) worst_ratio = bound / omitted;
            /* so the truncated sum is above the loss, by at most the bound */
            if (ns[j] <= 200) {
                double lt = cd_cylinder_loss_terms(tau, ns[j]), ref = tau > 0 ? ref_loss(tau) : 0;
                bad_terms += !(ref <= lt + 5e-16 && lt - bound <= ref + 5e-16);
            }
        }
    CHECK(bad == 0, "tail bound >= omitted terms (10 tau x 9 N): %d off", bad);
    CHECK(bad_terms == 0, "loss_terms - tail <= loss <= loss_terms: %d off", bad_terms);
    CHECK(worst_ratio < 3, "the bound is tight: bound / omitted <= %.3g", worst_ratio);
    printf("  tail bound / omitted terms: at most %.3g\n", worst_ratio);
    CHECK(cd_cylinder_loss_tail(-1, 3) == cd_cylinder_loss_tail(0, 3), "tail: negative tau counts as 0");
    CHECK(isnan(cd_cylinder_loss_tail(NAN, 3)), "tail: NaN tau gives NaN");
}

/* (iv) cd_cylinder_loss picks a series and meets tol. */
static void test_loss(void) {
    static const double tols[3] = {1e-6, 1e-10, 1e-14};
    int i, t, bad = 0, mono = 0;
    double worst[3] = {0, 0, 0}, prev = 0;
    for (i = 0; i <= 100; ++i) {
        double tau = 1e-8 * pow(1e9, i / 100.0), ref = ref_loss(tau);
        for (t = 0; t < 3; ++t) {
            double e = fabs(cd_cylinder_loss(tau, tols[t]) - ref);
            if (e > worst[t]) worst[t] = e;
            bad += !(e <= tols[t] + 5e-16);
        }
        mono += !(cd_cylinder_loss(tau, 1e-16) >= prev);
        prev = cd_cylinder_loss(tau, 1e-16);
    }
    CHECK(bad == 0, "loss(tau, tol) vs GSL series, tau in [1e-8, 10], 3 tol: %d off", bad);
    CHECK(mono == 0, "loss does not decrease with tau: %d off", mono);
    printf("  loss(tau, tol) vs GSL series on [1e-8, 10]: worst %.2g (tol 1e-6), %.2g (1e-10), %.2g (1e-14)\n",
           worst[0], worst[1], worst[2]);
    {
        double below = CD_CYLINDER_SHORT_TAU * (1 - 1e-9), above = CD_CYLINDER_SHORT_TAU * (1 + 1e-9);
        CHECK_NEAR(cd_cylinder_loss(below, 1e-15), ref_loss(below), 1.5e-15, "just below the switch");
        CHECK_NEAR(cd_cylinder_loss(above, 1e-15), ref_loss(above), 1.5e-15, "just above the switch");
    }
    CHECK_NEAR(cd_cylinder_loss(0.02, 0), ref_loss(0.02), 5e-16, "tol 0 means 1e-16");
    CHECK_NEAR(cd_cylinder_loss(1e-12, 1e-16), 4 * sqrt(1e-12 / M_PI) - 1e-12, 1e-17, "tiny tau");
    CHECK(cd_cylinder_loss(0, 1e-14) == 0, "loss(0) = 0");
    CHECK(fabs(cd_cylinder_loss(50, 1e-14) - 1) <= 1e-16, "loss(50) = 1");
    CHECK(cd_cylinder_loss(-1, 1e-14) == 0 && cd_cylinder_loss_terms(-1, 5) == 0 &&
              cd_cylinder_loss_short(-1, 5) == 0, "negative tau: nothing lost yet");
    CHECK(isnan(cd_cylinder_loss(NAN, 1e-14)) && isnan(cd_cylinder_loss_terms(NAN, 5)) &&
              isnan(cd_cylinder_loss_short(NAN, 5)), "NaN tau gives NaN");
    CHECK_NEAR(cd_cylinder_loss_terms(0.1, 5000), ref_loss_terms(0.1, 5000), 5e-16, "loss_terms(5000)");
    CHECK_NEAR(cd_cylinder_loss_terms(0, 1000), ref_loss_terms(0, 1000), 1e-14, "loss_terms(0, 1000)");
}

static double half_f(double tau, void *params) {
    return (params ? ref_loss(tau) : cd_cylinder_loss(tau, 1e-16)) - 0.5;
}

static double brent(int use_ref) {
    gsl_root_fsolver *rs = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    gsl_function F;
    double root = 0;
    int it = 0, st;
    F.function = half_f;
    F.params = use_ref ? (void *)&F : NULL;
    gsl_root_fsolver_set(rs, &F, 0.01, 0.2);
    do {
        gsl_root_fsolver_iterate(rs);
        root = gsl_root_fsolver_root(rs);
        st = gsl_root_test_interval(gsl_root_fsolver_x_lower(rs), gsl_root_fsolver_x_upper(rs), 0, 1e-15);
    } while (st == GSL_CONTINUE && ++it < 200);
    gsl_root_fsolver_free(rs);
    return root;
}

/* (v) the half time. */
static void test_half_time(void) {
    double h = cd_cylinder_half_tau(), b_mine = brent(0), b_ref = brent(1);
    CHECK_REL(h, b_mine, 1e-13, "half time vs Brent on cd_cylinder_loss");
    CHECK_REL(h, b_ref, 1e-13, "half time vs Brent on the GSL series");
    CHECK_NEAR(cd_cylinder_loss(h, 1e-16), 0.5, 2e-16, "loss(tau_1/2) = 1/2");
    CHECK_NEAR(h, 0.063, 5e-4, "tau_1/2 about 0.063 (Crank)");
    printf("  tau_1/2 = %.16f (Brent: %.16f on the code, %.16f on GSL)\n", h, b_mine, b_ref);
}

typedef struct prof_par { double tau; } prof_par;
static double prof_f(double rho, void *params) {
    const prof_par *p = params;
    return cd_cylinder_profile(rho, p->tau, 1, 0, 400) * rho;
}

/* (vi) the profile's limits, its integral, its arguments. */
static void test_profile(void) {
    static const double rhos[5] = {0.1, 0.3, 0.5, 0.7, 0.9};
    int i;
    double worst_n = 0;
    /* tau = 0: the Fourier-Bessel series of the constant C0, converging like 1/N inside */
    for (i = 0; i < 5; ++i) {
        double e1 = fabs(cd_cylinder_profile(rhos[i], 0, 0.3, 0.8, 1000) - 0.3);
        double e2 = fabs(cd_cylinder_profile(rhos[i], 0, 0.3, 0.8, 20000) - 0.3);
        if (e2 > worst_n) worst_n = e2;
        CHECK(e2 < 1e-4 && e2 < e1, "tau = 0, rho %g: |C - C0| %.3g (N = 1000), %.3g (N = 20000)",
              rhos[i], e1, e2);
    }
    printf("  tau = 0: |C - C0| <= %.2g with 20000 terms at rho in [0.1, 0.9]\n", worst_n);
    /* large tau: C1; the surface: C1 */
    for (i = 0; i < 5; ++i) {
        double a = alpha_gsl[0], one = 0.8 - 2 * (0.8 - 0.3) * exp(-a * a * 3) *
                                              gsl_sf_bessel_J0(a * rhos[i]) / (a * gsl_sf_bessel_J1(a));
        CHECK_NEAR(cd_cylinder_profile(rhos[i], 3, 0.3, 0.8, 50), one, 1e-16, "tau 3: one term left");
        CHECK_NEAR(cd_cylinder_profile(rhos[i], 20, 0.3, 0.8, 50), 0.8, 1e-15, "tau 20: C = C1");
    }
    CHECK_NEAR(cd_cylinder_profile(1, 0.01, 0.3, 0.8, 400), 0.8, 1e-15, "rho = 1: C = C1");
    CHECK_NEAR(cd_cylinder_profile(0, 0.001, 0.3, 0.8, 2000), 0.3, 1e-15, "centre at tau 1e-3: C0");
    /* 1 - 2 int_0^1 u rho drho = loss (u = (C - C1)/(C0 - C1)) */
    {
        gsl_integration_workspace *w = gsl_integration_workspace_alloc(200);
        static const double taus[3] = {0.02, 0.05, 0.2};
        for (i = 0; i < 3; ++i) {
            prof_par p;
            gsl_function F;
            double v, err;
            p.tau = taus[i];
            F.function = prof_f; F.params = &p;
            gsl_integration_qag(&F, 0, 1, 1e-15, 1e-13, 200, GSL_INTEG_GAUSS41, w, &v, &err);
            CHECK_NEAR(1 - 2 * v, cd_cylinder_loss(taus[i], 1e-16), 1e-12, "1 - 2 int profile = loss");
        }
        gsl_integration_workspace_free(w);
    }
    CHECK(cd_cylinder_profile(0.5, -1, 1, 0, 5) == 1 && cd_cylinder_profile(1, -1, 1, 0, 5) == 0,
          "profile: tau < 0 is the initial profile (C0 inside, C1 at the surface)");
    CHECK(cd_cylinder_profile(-0.3, 0.05, 1, 0, 50) == cd_cylinder_profile(0.3, 0.05, 1, 0, 50) &&
              cd_cylinder_profile(1.1, 1, 1, 0, 5) == 0,
          "profile: rho < 0 as |rho|, C1 outside the cylinder");
    CHECK(isnan(cd_cylinder_profile(NAN, 1, 1, 0, 5)) && isnan(cd_cylinder_profile(0.5, NAN, 1, 0, 5)),
          "profile: NaN in, NaN out");
    CHECK(cd_cylinder_profile(0.5, 0.1, 0.3, 0.8, 0) == 0.8, "profile with 0 terms is C1");
}

/* ======================================================================== */
/* the particle model on a circular sample                                    */
/* ======================================================================== */

/* A disc of radius R (in particle radii) cut from the hexagonal packing of radius-1
   disks (the idea of disc_build in examples/cylinder.c, rebuilt here): a sealed
   dem_hex block big enough, centred on the particle nearest its middle; the particles
   whose centre is within R of it and the links among them are kept; the rim (kept
   particles with fewer than 6 kept neighbours) is CD_FIXED at C1 = 0, the rest are
   CD_FREE at C0 = 1. a_cells = sqrt(N_all A / pi), N_all counting the rim;
   a_rim = the mean distance of the rim centres from the centre. */
typedef struct disc {
    int np, nl, n_rim;
    double *x, *y; /* relative to the centre particle */
    int *li, *lj;
    unsigned char *role;
    double a_cells, a_rim;
} disc;

static void disc_free(disc *d) {
    free(d->x); free(d->y); free(d->li); free(d->lj); free(d->role);
    memset(d, 0, sizeof *d);
}

/* Returns DEM_OK, a dem status, or 1 when the block would not hold the disc. */
static int disc_make(double R, disc *d) {
    const double s3 = sqrt(3.0);
    dem_hex h;
    int np, nl, i, k, m, centre = 0, st, *map = NULL, *deg = NULL, *li = NULL, *lj = NULL;
    double *x = NULL, *y = NULL, cx, cy, best = HUGE_VAL, rim = 0;
    memset(d, 0, sizeof *d);
    h.rows = 2 * (int)(R / s3) + 5; h.rows += h.rows % 2 == 0;
    h.cols = (int)R + 4; h.radius = 1; h.periodic_x = 0;
    if ((st = dem_hex_counts(&h, &np, &nl)) != DEM_OK) return st;
    x = malloc(sizeof(double) * (size_t)np); y = malloc(sizeof(double) * (size_t)np);
    map = malloc(sizeof(int) * (size_t)np); deg = calloc((size_t)np, sizeof(int));
    li = malloc(sizeof(int) * (size_t)nl); lj = malloc(sizeof(int) * (size_t)nl);
    if (!x || !y || !map || !deg || !li || !lj) { st = DEM_ERR_CAPACITY; goto out; }
    if ((st = dem_hex_build(&h, x, y, NULL, np, li, lj, nl)) != DEM_OK) goto out;
    for (i = 0; i < np; ++i) { /* the particle nearest the middle of the block */
        double dx = x[i] - dem_hex_width(&h) / 2, dy = y[i] - (1 + (h.rows - 1) * s3) / 2;
        if (dx * dx + dy * dy < best) { best = dx * dx + dy * dy; centre = i; }
    }
    cx = x[centre]; cy = y[centre];
    /* the block holds the disc with a particle to spare on every side */
    if (!(cx - R > 2 && dem_hex_width(&h) - cx - R > 2 && cy - R > 2 && 2 + (h.rows - 1) * s3 - cy - R > 2)) {
        st = 1;
        goto out;
    }
    for (i = 0; i < np; ++i) {
        double r2 = (x[i] - cx) * (x[i] - cx) + (y[i] - cy) * (y[i] - cy);
        map[i] = r2 <= R * R * (1 + 1e-12) ? d->np++ : -1;
    }
    for (k = 0; k < nl; ++k)
        if (map[li[k]] >= 0 && map[lj[k]] >= 0) { d->nl++; deg[li[k]]++; deg[lj[k]]++; }
    d->x = malloc(sizeof(double) * (size_t)d->np); d->y = malloc(sizeof(double) * (size_t)d->np);
    d->role = malloc((size_t)d->np);
    d->li = malloc(sizeof(int) * (size_t)d->nl + 1); d->lj = malloc(sizeof(int) * (size_t)d->nl + 1);
    if (!d->x || !d->y || !d->role || !d->li || !d->lj) { st = DEM_ERR_CAPACITY; goto out; }
    for (i = 0; i < np; ++i) {
        if ((m = map[i]) < 0) continue;
        d->x[m] = x[i] - cx; d->y[m] = y[i] - cy;
        d->role[m] = deg[i] < 6 ? CD_FIXED : CD_FREE;
        if (deg[i] < 6) { d->n_rim++; rim += sqrt(d->x[m] * d->x[m] + d->y[m] * d->y[m]); }
    }
    for (k = 0, m = 0; k < nl; ++k)
        if (map[li[k]] >= 0 && map[lj[k]] >= 0) { d->li[m] = map[li[k]]; d->lj[m] = map[lj[k]]; ++m; }
    d->a_rim = d->n_rim ? rim / d->n_rim : 0;
    d->a_cells = sqrt(d->np * dem_hex_cell_area(1.0) / M_PI);
out:
    free(x); free(y); free(map); free(deg); free(li); free(lj);
    if (st) disc_free(d);
    return st;
}

/* dem.h's disc builder against the independent cut above (disc_make): the
   same disks, in the same order at the same positions, the same links and
   the same rim, for several radii. */
static void test_disc_builder(void) {
    static const double radii[5] = {2.5, 10, 20, 40, 48};
    int k;
    for (k = 0; k < 5; ++k) {
        disc ref;
        dem_disc spec = dem_default_disc();
        double *x = NULL, *y = NULL;
        int *li = NULL, *lj = NULL, np = -1, nl = -1, i, same_pos = 1, same_links = 1, same_rim = 1, st;
        unsigned char *lost = NULL;
        st = disc_make(radii[k], &ref);
        if (!CHECK(st == DEM_OK, "R = %g: independent cut status %d", radii[k], st)) continue;
        spec.radius = radii[k]; spec.disk_radius = 1;
        st = dem_disc_counts(&spec, &np, &nl);
        CHECK(st == DEM_OK && np == ref.np && nl == ref.nl, "R = %g: builder %d disks %d links, cut %d, %d", radii[k],
              np, nl, ref.np, ref.nl);
        if (st == DEM_OK && np == ref.np && nl == ref.nl) {
            x = malloc(sizeof(double) * (size_t)np); y = malloc(sizeof(double) * (size_t)np);
            lost = malloc((size_t)np);
            li = malloc(sizeof(int) * (size_t)nl + 1); lj = malloc(sizeof(int) * (size_t)nl + 1);
            st = dem_disc_build(&spec, x, y, lost, np, li, lj, nl);
            CHECK(st == DEM_OK, "R = %g: build %s", radii[k], dem_status_message(st));
            for (i = 0; i < np; ++i) {
                same_pos &= x[i] == ref.x[i] && y[i] == ref.y[i];
                same_rim &= (lost[i] > 0) == (ref.role[i] == CD_FIXED);
            }
            for (i = 0; i < nl; ++i) same_links &= li[i] == ref.li[i] && lj[i] == ref.lj[i];
            CHECK(same_pos, "R = %g: positions differ from the independent cut", radii[k]);
            CHECK(same_links, "R = %g: links differ from the independent cut", radii[k]);
            CHECK(same_rim, "R = %g: rim differs from the independent cut", radii[k]);
            printf("  R %-4g %5d disks, %5d links: builder and independent cut %s\n", radii[k], np, nl,
                   same_pos && same_links && same_rim ? "identical" : "DIFFER");
        }
        free(x); free(y); free(lost); free(li); free(lj);
        disc_free(&ref);
    }
}

typedef struct disc_result {
    double err_cells, err_rim;   /* largest |released/M_inf - eq. 12| at the sampled times */
    double late_cells, late_rim; /* the same over tau >= 0.05 (each in its own a) */
    double budget;               /* |held + released - initial| / initial at the end */
    double worst_out;            /* tau_cells >= 0.3: largest distance outside [eq12(a_cells), eq12(a_rim)] */
    long steps, samples, late_samples, outside;
    int status;
} disc_result;

/* D_p = 6, D_m = sqrt(3) D_p, dt = s.dt_max. Runs max_steps steps (if > 0) or until
   tau = D_m t / a_cells^2 reaches tau_end, sampling every step while tau < 0.02 and
   then at least nsample evenly spaced times (every step when dt is coarser). The
   final concentrations are copied to c_out when it is not NULL. */
/* The amount held by the non-fixed particles (cd_get_stats; NaN when refused). */
static double disc_held(const cd_system *s) {
    cd_stats st;
    return cd_get_stats(s, &st) == CD_OK ? st.held : NAN;
}

static disc_result disc_run(const disc *d, double tau_end, long max_steps, int nsample, double *c_out) {
    const double dp = 6, dm = sqrt(3.0) * dp, area = dem_hex_cell_area(1.0);
    double *c = malloc(sizeof(double) * (size_t)d->np);
    double held0, m_inf = (d->np - d->n_rim) * area * (1.0 - 0.0), t_end, next = 0;
    double a2c = d->a_cells * d->a_cells, a2r = d->a_rim * d->a_rim;
    cd_system s = cd_default_system();
    disc_result r;
    int i;
    memset(&r, 0, sizeof r);
    if (!c) { r.status = CD_ERR_INVALID_ARGUMENT; goto done; }
    for (i = 0; i < d->np; ++i) c[i] = d->role[i] == CD_FIXED ? 0.0 : 1.0;
    s.p.n = d->np; s.p.c = c; s.p.measure = NULL; s.p.measure_all = area; s.p.role = d->role;
    s.l.n = d->nl; s.l.i = d->li; s.l.j = d->lj; s.l.g = NULL; s.l.g_all = dp;
    s.work_bytes = cd_work_bytes(&s, CD_EULER);
    if (!(s.work = malloc(s.work_bytes))) { r.status = CD_ERR_WORK_SIZE; goto done; }
    if ((r.status = cd_prepare(&s)) != CD_OK) goto done;
    held0 = disc_held(&s);
    t_end = tau_end * a2c / dm;
    while (max_steps > 0 ? r.steps < max_steps : r.steps * (double)s.dt_max < t_end * (1 - 1e-12)) {
        double t, tau_c, tau_r, loss, sc, sr, e;
        if ((r.status = cd_step(&s, CD_EULER, s.dt_max)) != CD_OK) goto done;
        t = ++r.steps * (double)s.dt_max;
        tau_c = dm * t / a2c;
        if (!(tau_c < 0.02 || t >= next)) continue;
        while (next <= t) next += t_end / nsample;
        tau_r = dm * t / a2r;
        loss = s.released / m_inf;
        sc = cd_cylinder_loss(tau_c, 1e-12);
        sr = cd_cylinder_loss(tau_r, 1e-12);
        r.samples++;
        if ((e = fabs(loss - sc)) > r.err_cells) r.err_cells = e;
        if (tau_c >= 0.05 && e > r.late_cells) r.late_cells = e;
        if ((e = fabs(loss - sr)) > r.err_rim) r.err_rim = e;
        if (tau_r >= 0.05 && e > r.late_rim) r.late_rim = e;
        if (tau_c >= 0.3) {
            double lo = sc < sr ? sc : sr, hi = sc < sr ? sr : sc;
            double out = loss < lo ? lo - loss : loss > hi ? loss - hi : 0;
            r.late_samples++;
            r.outside += out > 0;
            if (out > r.worst_out) r.worst_out = out;
        }
    }
    r.budget = fabs(disc_held(&s) + s.released - held0) / held0;
    if (c_out) memcpy(c_out, c, sizeof(double) * (size_t)d->np);
done:
    free(c); free(s.work);
    return r;
}

/* (vii) the particle model on a circular sample against Crank's eq. 12. */
static void test_disc_particles(void) {
    static const double radii[3] = {10, 20, 40};
    disc_result r[3];
    int k;
    for (k = 0; k < 3; ++k) {
        disc d;
        int st = disc_make(radii[k], &d);
        memset(&r[k], 0, sizeof r[k]);
        r[k].err_cells = r[k].err_rim = NAN;
        if (!CHECK(st == DEM_OK, "disc R = %g: builder status %d", radii[k], st)) continue;
        CHECK(d.n_rim > 0 && d.n_rim < d.np && d.a_rim < radii[k] && d.a_cells > radii[k],
              "R = %g: %d particles, %d rim, a_rim %.4f < R < a_cells %.4f", radii[k], d.np, d.n_rim, d.a_rim,
              d.a_cells);
        r[k] = disc_run(&d, 1.0, 0, 2000, NULL);
        CHECK(r[k].status == CD_OK, "R = %g: %s", radii[k], cd_status_message(r[k].status));
        CHECK(r[k].budget < 1e-13, "R = %g: |held + released - initial| / initial = %.3g", radii[k], r[k].budget);
        printf("  R %-3g %5d particles (%3d rim), a_cells %7.4f, a_rim %7.4f, %5ld steps, %5ld samples: "
               "max |loss - eq. 12| %.4f (a_cells), %.4f (a_rim); tau >= 0.05: %.4f, %.4f; budget %.1e\n",
               radii[k], d.np, d.n_rim, d.a_cells, d.a_rim, r[k].steps, r[k].samples, r[k].err_cells,
               r[k].err_rim, r[k].late_cells, r[k].late_rim, r[k].budget);
        printf("        tau >= 0.3: %ld of %ld samples outside [eq. 12 (a_cells), eq. 12 (a_rim)], by at most %.2g\n",
               r[k].outside, r[k].late_samples, r[k].worst_out);
        disc_free(&d);
    }
    /* the error falls with R at order ~0.8 approaching 1 (examples/cylinder.c's study) */
    CHECK(r[0].err_cells > r[1].err_cells && r[1].err_cells > r[2].err_cells,
          "error falls with R: %.4f, %.4f, %.4f", r[0].err_cells, r[1].err_cells, r[2].err_cells);
    CHECK(r[0].err_cells / r[1].err_cells >= 1.4, "err(10) / err(20) = %.3f >= 1.4", r[0].err_cells / r[1].err_cells);
    CHECK(r[1].err_cells / r[2].err_cells >= 1.5, "err(20) / err(40) = %.3f >= 1.5", r[1].err_cells / r[2].err_cells);
    CHECK(r[2].err_cells < 0.03, "err(40) = %.4f < 0.03", r[2].err_cells);
    printf("  observed orders: %.2f (10 -> 20), %.2f (20 -> 40)\n", log(r[0].err_cells / r[1].err_cells) / log(2.0),
           log(r[1].err_cells / r[2].err_cells) / log(2.0));
    /* Late times. The simulated loss does NOT stay between eq. 12 with a = a_cells and with
       a = a_rim at tau >= 0.3 (measured: most samples fall just outside, by up to ~8e-4, the
       line printed above), so what is checked is that a_cells is the better radius there:
       the largest difference over tau >= 0.05 is smaller with a_cells than with a_rim. */
    for (k = 1; k < 3; ++k)
        CHECK(r[k].late_cells < r[k].late_rim, "R = %g, tau >= 0.05: max diff %.4f (a_cells) < %.4f (a_rim)",
              radii[k], r[k].late_cells, r[k].late_rim);
    /* the 2D symmetry: after 200 steps the field is 6-fold symmetric about the centre */
    {
        disc d;
        double *c = NULL, worst = 0, worst_pos = 0, lo = HUGE_VAL, hi = -HUGE_VAL;
        int st = disc_make(20, &d), i, j, bad_role = 0, *hits = NULL;
        if (CHECK(st == DEM_OK, "disc R = 20: builder status %d", st)) {
            disc_result rs;
            c = malloc(sizeof(double) * (size_t)d.np);
            hits = calloc((size_t)d.np, sizeof(int));
            rs = disc_run(&d, 1.0, 200, 2000, c);
            CHECK(rs.status == CD_OK && rs.steps == 200, "R = 20, 200 steps: %s", cd_status_message(rs.status));
            for (i = 0; i < d.np; ++i) {
                double xr = 0.5 * d.x[i] - 0.5 * sqrt(3.0) * d.y[i], yr = 0.5 * sqrt(3.0) * d.x[i] + 0.5 * d.y[i];
                double best = HUGE_VAL;
                int image = 0;
                for (j = 0; j < d.np; ++j) {
                    double e = (d.x[j] - xr) * (d.x[j] - xr) + (d.y[j] - yr) * (d.y[j] - yr);
                    if (e < best) { best = e; image = j; }
                }
                if (sqrt(best) > worst_pos) worst_pos = sqrt(best);
                hits[image]++;
                bad_role += d.role[i] != d.role[image];
                if (fabs(c[i] - c[image]) > worst) worst = fabs(c[i] - c[image]);
                if (d.role[i] == CD_FREE) { if (c[i] < lo) lo = c[i]; if (c[i] > hi) hi = c[i]; }
            }
            for (i = 0, j = 0; i < d.np; ++i) j += hits[i] != 1;
            CHECK(worst_pos < 1e-9 && j == 0, "rotation by 60 degrees maps the sample onto itself "
                  "(position error %.2g, %d particles not hit once)", worst_pos, j);
            CHECK(bad_role == 0, "the rim is 6-fold symmetric: %d roles differ from their image's", bad_role);
            CHECK(hi > 0.01 && hi - lo > 0.5 * hi, "the field is not flat after 200 steps: free c in [%.3f, %.3f]",
                  lo, hi);
            CHECK(worst <= 1e-12, "R = 20, 200 steps: max |c - c(rotated by 60 degrees)| = %.3g", worst);
            printf("  R 20, 200 steps: max |c - c rotated by 60 degrees| = %.2g (free c in [%.3f, %.3f])\n", worst,
                   lo, hi);
            disc_free(&d);
        }
        free(c); free(hits);
    }
}

int main(void) {
    gsl_set_error_handler_off();
    gsl_zeros_init();
    RUN(test_bessel_values);
    RUN(test_bessel_zeros);
    RUN(test_mol);
    RUN(test_short);
    RUN(test_tail);
    RUN(test_loss);
    RUN(test_half_time);
    RUN(test_profile);
    RUN(test_disc_builder);
    RUN(test_disc_particles);
    free(alpha_gsl);
    free(raw_gsl);
    return check_summary();
}
