/* test_coaldiff.c - tests of coaldiff.h, with GSL as the independent reference.

   References used (none is a number taken from the code's own output):
     - exact bookkeeping (held + released = initial) and the discrete maximum principle;
     - the exact linear steady state;
     - the exact fully discrete solution of the row-averaged 1D system, from
       GSL's symmetric eigensolver (gsl_eigen_symmv);
     - a Chebyshev method-of-lines solution of the heat equation integrated with
       gsl_odeiv2 (msbdf), started from the exact image (erfc) solution;
     - Crank's series re-implemented here with gsl_sf_erfc / gsl_sf_exp, the half
       time found with gsl_root_fsolver_brent, ierfc by gsl_integration_qagiu.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I. tests/test_coaldiff.c \
              -lgsl -lgslcblas -lm */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_roots.h>
#include <gsl/gsl_sf_erf.h>
#include <gsl/gsl_sf_exp.h>
#include <gsl/gsl_sf_log.h>

#include "coaldiff.h"
#include "dem.h"
#include "check.h"
#include "cd_test_util.h"

/* ======================================================================== */
/* helpers                                                                    */
/* ======================================================================== */

/* A fixed-seed 64-bit LCG (Knuth's MMIX constants), uniform in [0, 1). */
static uint64_t lcg_state = 12345u;
static double lcg_uniform(void) {
    lcg_state = lcg_state * 6364136223846793005u + 1442695040888963407u;
    return (double)(lcg_state >> 11) * (1.0 / 9007199254740992.0);
}

/* The paper's sheet on a hexagonal packing (dem.h): top row CD_FIXED at
   c_top, bottom row CD_FIXED at c_bottom, the rest CD_FREE at c0, measure =
   the cell area, uniform conductance g_all = dp. Optional per-link g and
   exposure arrays are allocated too (and left unused until pointed at). */
typedef struct sheet {
    dem_hex h;
    int np, nl;
    double *x, *y;
    int *row, *li, *lj;
    cd_real *c, *m, *g, *k_env, *c_env;
    void *work;
    unsigned char *role;
    double area, c_top, c_bottom, c0;
    cd_system s;
} sheet;

static void sheet_init(sheet *sh, int rows, int cols, int periodic, double r, double dp,
                       double c_top, double c_bottom, double c0) {
    int i, st;
    memset(sh, 0, sizeof *sh);
    sh->h.rows = rows; sh->h.cols = cols; sh->h.radius = r; sh->h.periodic_x = periodic;
    st = dem_hex_counts(&sh->h, &sh->np, &sh->nl);
    if (st) { printf("sheet_init: %s\n", dem_status_message(st)); exit(2); }
    sh->x = malloc(sizeof(double) * (size_t)sh->np);
    sh->y = malloc(sizeof(double) * (size_t)sh->np);
    sh->row = malloc(sizeof(int) * (size_t)sh->np);
    sh->li = malloc(sizeof(int) * (size_t)sh->nl);
    sh->lj = malloc(sizeof(int) * (size_t)sh->nl);
    sh->c = malloc(sizeof(cd_real) * (size_t)sh->np);
    sh->m = malloc(sizeof(cd_real) * (size_t)sh->np);
    sh->k_env = calloc((size_t)sh->np, sizeof(cd_real));
    sh->c_env = calloc((size_t)sh->np, sizeof(cd_real));
    sh->g = malloc(sizeof(cd_real) * (size_t)sh->nl);
    sh->role = malloc((size_t)sh->np);
    st = dem_hex_build(&sh->h, sh->x, sh->y, sh->row, sh->np, sh->li, sh->lj, sh->nl);
    if (st) { printf("sheet_init: %s\n", dem_status_message(st)); exit(2); }
    sh->area = dem_hex_cell_area(r);
    sh->c_top = c_top; sh->c_bottom = c_bottom; sh->c0 = c0;
    for (i = 0; i < sh->np; ++i) {
        int k = sh->row[i];
        sh->m[i] = (cd_real)sh->area;
        sh->role[i] = k == 0 || k == rows - 1 ? CD_FIXED : CD_FREE;
        sh->c[i] = (cd_real)(k == 0 ? c_bottom : k == rows - 1 ? c_top : c0);
    }
    for (i = 0; i < sh->nl; ++i) sh->g[i] = (cd_real)dp;
    sh->s = cd_default_system();
    sh->s.p.n = sh->np; sh->s.p.c = sh->c; sh->s.p.measure = sh->m; sh->s.p.role = sh->role;
    sh->s.l.n = sh->nl; sh->s.l.i = sh->li; sh->s.l.j = sh->lj; sh->s.l.g = NULL;
    sh->s.l.g_all = (cd_real)dp;
    sh->work = work_for(&sh->s);
}

static void sheet_free(sheet *sh) {
    free(sh->x); free(sh->y); free(sh->row); free(sh->li); free(sh->lj); free(sh->c);
    free(sh->m); free(sh->k_env); free(sh->c_env); free(sh->work); free(sh->g); free(sh->role);
}

/* The exact steady state: linear in y between the centres of the fixed rows. */
static double sheet_linear(const sheet *sh, double y) {
    double y0 = sh->h.radius, y1 = sh->h.radius + (sh->h.rows - 1) * sqrt(3.0) * sh->h.radius;
    return sh->c_bottom + (sh->c_top - sh->c_bottom) * (y - y0) / (y1 - y0);
}

/* M_inf = held(0) - held(steady state), from the set-up, not from the code. */
static double sheet_m_inf(const sheet *sh) {
    double sum = 0;
    int i;
    for (i = 0; i < sh->np; ++i)
        if (sh->role[i] != CD_FIXED) sum += sh->area * (sh->c0 - sheet_linear(sh, sh->y[i]));
    return sum;
}

/* Steps n times at dt; returns the first non-OK status. */
static int sheet_run(sheet *sh, int n, double dt) {
    int k, st = CD_OK;
    for (k = 0; k < n && st == CD_OK; ++k) st = cd_step(&sh->s, CD_EULER, (cd_real)dt);
    return st;
}

/* ======================================================================== */
/* (b) conservation, positivity, maximum principle                           */
/* ======================================================================== */

/* held + released = initial over a long run; fixed particles never change;
   at dt = dt_max every step is a convex combination, so every concentration
   stays within the initial extremes. Returns nothing; records checks. */
static void run_budget(sheet *sh, int steps, double lo, double hi, const char *label) {
    double initial = held_of(&sh->s), worst = 0, cmin = HUGE_VAL, cmax = -HUGE_VAL;
    int k, i, st = CD_OK, fixed_moved = 0;
    for (k = 0; k < steps && st == CD_OK; ++k) {
        st = cd_step(&sh->s, CD_EULER, sh->s.dt_max);
        if (k % 1000 == 999 || k == steps - 1) { /* the budget, now and then */
            double err = fabs(held_of(&sh->s) + sh->s.released - initial) / initial;
            if (err > worst) worst = err;
        }
        for (i = 0; i < sh->np; ++i) {
            double c = (double)sh->c[i];
            if (c < cmin) cmin = c;
            if (c > cmax) cmax = c;
        }
    }
    for (i = 0; i < sh->np; ++i)
        if (sh->role[i] == CD_FIXED &&
            sh->c[i] != (cd_real)(sh->row[i] == 0 ? sh->c_bottom : sh->c_top)) ++fixed_moved;
    CHECK(st == CD_OK, "%s: step status %s", label, cd_status_message(st));
    CHECK(worst < 1e-13, "%s: |held + released - initial| / initial = %.3g after %d steps", label,
          worst, steps);
    CHECK(sh->s.released > 0, "%s: nothing released (%g)", label, sh->s.released);
    CHECK(fixed_moved == 0, "%s: %d fixed particles changed", label, fixed_moved);
    CHECK(cmin >= lo && cmax <= hi, "%s: concentrations in [%.17g, %.17g], not within [%g, %g]",
          label, cmin, cmax, lo, hi);
}

static void test_conservation(void) {
    sheet sh;
    int i, n_exposed = 0;
    /* the paper's sheet, uniform g_all = D_p */
    sheet_init(&sh, 68, 30, 0, 1.0, 6.0, 0.5, 0.2, 0.6);
    CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
    run_budget(&sh, 100000, 0.2, 0.6, "paper sheet, g_all");
    sheet_free(&sh);

    /* per-link conductances in [1, 10] and exposed side particles, c_env = 0 */
    sheet_init(&sh, 68, 30, 0, 1.0, 6.0, 0.5, 0.2, 0.6);
    lcg_state = 2024;
    for (i = 0; i < sh.nl; ++i) sh.g[i] = (cd_real)(1 + 9 * lcg_uniform());
    for (i = 0; i < sh.np; ++i) {
        int side = sh.x[i] < 2.5 || sh.x[i] > 2 * 30 - 2.5;
        if (sh.role[i] == CD_FREE && side) {
            sh.role[i] = CD_EXPOSED;
            sh.k_env[i] = (cd_real)(1 + 9 * lcg_uniform());
            sh.c_env[i] = 0;
            ++n_exposed;
        }
    }
    sh.s.l.g = sh.g;
    sh.s.p.k_env = sh.k_env;
    sh.s.p.c_env = sh.c_env;
    CHECK(n_exposed == 2 * 66, "%d exposed side particles", n_exposed); /* both ends of every free row */
    CHECK(cd_prepare(&sh.s) == CD_OK, "prepare, per-link g and exposure");
    run_budget(&sh, 100000, 0.0, 0.6, "per-link g, exposed sides");
    sheet_free(&sh);
}

/* One step by hand, for the sign conventions of eq. (1) and of the exposure
   term: particles 0 (free), 1 (fixed), 2 (exposed), links 0-1, 1-2, 2-0. */
static void test_step_by_hand(void) {
    cd_real c[3] = {0.9, 0.3, 0.5}, m[3] = {2.0, 1.0, 4.0}, g[3] = {1.5, 0.5, 2.0};
    cd_real k_env[3] = {0, 0, 3.0}, c_env[3] = {0, 0, 0.1};
    double work[128];
    unsigned char role[3] = {CD_FREE, CD_FIXED, CD_EXPOSED};
    int li[3] = {0, 1, 2}, lj[3] = {1, 2, 0};
    cd_system s = cd_default_system();
    double dt, q01, q12, q20, out, dt_free, dt_exposed;
    s.p.n = 3; s.p.c = c; s.p.measure = m; s.p.role = role; s.p.k_env = k_env; s.p.c_env = c_env;
    s.l.n = 3; s.l.i = li; s.l.j = lj; s.l.g = g;
    s.work = work; s.work_bytes = sizeof work;
    CHECK(cd_work_bytes(&s, CD_RKL2) <= sizeof work, "work block size");
    /* Gershgorin: m_i / (sum of its conductances + k_env), non-fixed particles only */
    dt_free = 2.0 / (1.5 + 2.0);
    dt_exposed = 4.0 / (0.5 + 2.0 + 3.0);
    CHECK(cd_prepare(&s) == CD_OK, "prepare");
    CHECK_REL(s.dt_max, dt_free < dt_exposed ? dt_free : dt_exposed, 1e-15, "dt_max by hand");
    CHECK_REL(stable_dt(&s), s.dt_max, 1e-15, "cd_stable_dt = dt_max");
    dt = 0.25;
    q01 = dt * 1.5 * (0.9 - 0.3); /* from 0 to 1 */
    q12 = dt * 0.5 * (0.3 - 0.5); /* from 1 to 2 */
    q20 = dt * 2.0 * (0.5 - 0.9); /* from 2 to 0 */
    out = dt * 3.0 * (0.5 - 0.1);  /* from 2 to the environment */
    CHECK(cd_step(&s, CD_EULER, dt) == CD_OK, "step");
    CHECK_NEAR(c[0], 0.9 + (-q01 + q20) / 2.0, 1e-15, "free particle");
    CHECK(c[1] == (cd_real)0.3, "fixed particle changed to %.17g", (double)c[1]);
    CHECK_NEAR(c[2], 0.5 + (q12 - q20 - out) / 4.0, 1e-15, "exposed particle");
    CHECK_NEAR(s.released, (q01 - q12) + out, 1e-15, "released = into fixed + to environment");

    /* NULL role and NULL measure: all free, measure_all */
    {
        cd_real c2[2] = {1.0, 0.0};
        int a[1] = {0}, b[1] = {1};
        cd_system t = cd_default_system();
        t.p.n = 2; t.p.c = c2; t.p.measure_all = 4.0;
        t.work = work; t.work_bytes = sizeof work;
        t.l.n = 1; t.l.i = a; t.l.j = b; t.l.g_all = 2.0;
        CHECK(cd_prepare(&t) == CD_OK, "prepare, all free");
        CHECK_REL(t.dt_max, 4.0 / 2.0, 1e-15, "dt_max = measure_all / g_all");
        CHECK(cd_step(&t, CD_EULER, 0.5) == CD_OK, "step, all free");
        CHECK_NEAR(c2[0], 1.0 - 0.5 * 2.0 * 1.0 / 4.0, 1e-15, "all free, particle 0");
        CHECK_NEAR(c2[1], 0.0 + 0.5 * 2.0 * 1.0 / 4.0, 1e-15, "all free, particle 1");
        CHECK(t.released == 0, "all free: released %g", t.released);
        CHECK_NEAR(held_of(&t), 4.0, 1e-15, "all free: held = 4 (1 + 0)");
    }
}

/* ======================================================================== */
/* (c) the steady state                                                      */
/* ======================================================================== */

/* Runs until no concentration changes by more than 1e-14 in a step, then
   compares every particle with the linear profile between the fixed rows. */
static void steady_state(int periodic, const char *label) {
    sheet sh;
    cd_real *prev;
    double change = HUGE_VAL, worst = 0;
    int steps = 0, i, st = CD_OK;
    sheet_init(&sh, 68, 30, periodic, 1.0, 6.0, 0.5, 0.2, 0.6);
    prev = malloc(sizeof(cd_real) * (size_t)sh.np);
    CHECK(cd_prepare(&sh.s) == CD_OK, "%s: prepare", label);
    while (change >= 1e-14 && steps < 400000 && st == CD_OK) {
        memcpy(prev, sh.c, sizeof(cd_real) * (size_t)sh.np);
        st = cd_step(&sh.s, CD_EULER, sh.s.dt_max);
        ++steps;
        change = 0;
        for (i = 0; i < sh.np; ++i)
            if (fabs((double)sh.c[i] - prev[i]) > change) change = fabs((double)sh.c[i] - prev[i]);
    }
    CHECK(st == CD_OK && change < 1e-14, "%s: not converged after %d steps (change %g)", label,
          steps, change);
    for (i = 0; i < sh.np; ++i) {
        double e = fabs((double)sh.c[i] - sheet_linear(&sh, sh.y[i]));
        if (e > worst) worst = e;
    }
    CHECK(worst < 1e-10, "%s: steady state off the linear profile by %.3g", label, worst);
    /* and the fractional loss has reached 1 */
    CHECK_NEAR(sh.s.released / sheet_m_inf(&sh), 1.0, 1e-10, "steady state: M_t/M_inf = 1");
    free(prev);
    sheet_free(&sh);
}

static void test_steady_state(void) {
    steady_state(0, "sealed sides");
    steady_state(1, "periodic sides");
}

/* ======================================================================== */
/* (d) exactness against the discrete 1D theory                              */
/* ======================================================================== */

/* With periodic sides every row stays uniform, and each particle has two
   links up and two down (its in-row links carry no flux), so the rows obey
   dC_k/dt = (2 D_p / A)(C_{k+1} - 2 C_k + C_{k-1}), k = 1..K-2, C_0 and C_{K-1}
   fixed. Explicit Euler on it is u^n = V diag(1 - dt lambda)^n V^T u^0 for the
   deviation u from the linear steady state (which the scheme keeps exactly).
   Fills cth[k] (k = 0..K-1) with the row concentrations after n steps and
   returns the fractional loss 1 - sum u^n / sum u^0. */
static double discrete_theory(int K, double dp, double area, double dt, int n, double c_top,
                              double c_bottom, double c0, double *cth) {
    int nf = K - 2, i, j, mode;
    gsl_matrix *L = gsl_matrix_calloc((size_t)nf, (size_t)nf);
    gsl_matrix *V = gsl_matrix_alloc((size_t)nf, (size_t)nf);
    gsl_vector *lam = gsl_vector_alloc((size_t)nf);
    gsl_eigen_symmv_workspace *ws = gsl_eigen_symmv_alloc((size_t)nf);
    double *u0 = malloc(sizeof(double) * (size_t)nf), sum0 = 0, sumn = 0, a = 2 * dp / area;
    for (i = 0; i < nf; ++i) {
        gsl_matrix_set(L, (size_t)i, (size_t)i, 2 * a);
        if (i > 0) gsl_matrix_set(L, (size_t)i, (size_t)i - 1, -a);
        if (i + 1 < nf) gsl_matrix_set(L, (size_t)i, (size_t)i + 1, -a);
        u0[i] = c0 - (c_bottom + (c_top - c_bottom) * (i + 1.0) / (K - 1));
        sum0 += u0[i];
    }
    gsl_eigen_symmv(L, lam, V, ws);
    for (i = 0; i < K; ++i) cth[i] = c_bottom + (c_top - c_bottom) * (double)i / (K - 1);
    for (mode = 0; mode < nf; ++mode) {
        double proj = 0, amp;
        for (i = 0; i < nf; ++i) proj += gsl_matrix_get(V, (size_t)i, (size_t)mode) * u0[i];
        amp = gsl_pow_int(1 - dt * gsl_vector_get(lam, (size_t)mode), n) * proj;
        for (j = 0; j < nf; ++j) cth[j + 1] += amp * gsl_matrix_get(V, (size_t)j, (size_t)mode);
    }
    for (i = 1; i <= nf; ++i)
        sumn += cth[i] - (c_bottom + (c_top - c_bottom) * (double)i / (K - 1));
    free(u0);
    gsl_eigen_symmv_free(ws);
    gsl_vector_free(lam);
    gsl_matrix_free(V);
    gsl_matrix_free(L);
    return 1 - sumn / sum0;
}

static void test_discrete_exactness(void) {
    const int K = 68, cols = 30, checkpoints[] = {1, 10, 100, 500};
    double dps[] = {6.0, 2.5}, fracs[] = {1.0, 0.7};
    double *cth = malloc(sizeof(double) * K);
    int run;
    for (run = 0; run < 2; ++run) {
        sheet sh;
        double m_inf, dt, worst_row = 0, loss_wrong;
        int done = 0, cp, i;
        sheet_init(&sh, K, cols, 1, 1.0, dps[run], 0.5, 0.2, 0.6);
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        dt = fracs[run] * (double)sh.s.dt_max;
        m_inf = sheet_m_inf(&sh);
        for (cp = 0; cp < 4; ++cp) {
            double loss_th, worst = 0;
            CHECK(sheet_run(&sh, checkpoints[cp] - done, dt) == CD_OK, "steps");
            done = checkpoints[cp];
            loss_th = discrete_theory(K, dps[run], sh.area, dt, done, 0.5, 0.2, 0.6, cth);
            for (i = 0; i < sh.np; ++i) {
                double e = fabs((double)sh.c[i] - cth[sh.row[i]]);
                if (e > worst) worst = e;
                /* every row stays uniform (to round-off) */
                e = fabs((double)sh.c[i] - (double)sh.c[sh.row[i] * cols]);
                if (e > worst_row) worst_row = e;
            }
            CHECK(worst < 1e-11, "D_p %g, dt %g dt_max, %d steps: particle vs 1D theory %.3g",
                  dps[run], fracs[run], done, worst);
            CHECK_NEAR(sh.s.released / m_inf, loss_th, 1e-11, "M_t/M_inf vs the 1D theory");
        }
        CHECK(worst_row < 1e-14, "rows not uniform: %.3g", worst_row);
        /* The comparison has power: the same theory with the disk's own area
           pi r^2 as the measure (a plausible mistake) is far off. */
        loss_wrong = discrete_theory(K, dps[run], M_PI, dt, done, 0.5, 0.2, 0.6, cth);
        CHECK(fabs(sh.s.released / m_inf - loss_wrong) > 1e-4,
              "the test cannot tell the cell area from pi r^2 (%.3g)",
              fabs(sh.s.released / m_inf - loss_wrong));
        sheet_free(&sh);
    }
    free(cth);
}

/* ======================================================================== */
/* (e) Crank's plane sheet                                                    */
/* ======================================================================== */

/* Exact solution (method of images) of w_t = w_xx on (0,1), w = 0 at both ends,
   w(x,0) = a + b x: the odd 2-periodic extension of the initial data convolved
   with the heat kernel, piece by linear piece, with erfc and exp. */
static double image_piece(double x, double tau, double p, double q, double al, double be) {
    double s = 2 * sqrt(tau);
    return (al + be * x) * 0.5 * (gsl_sf_erfc((p - x) / s) - gsl_sf_erfc((q - x) / s)) +
           be * sqrt(tau / M_PI) * (exp(-(p - x) * (p - x) / (4 * tau)) - exp(-(q - x) * (q - x) / (4 * tau)));
}
static double image_solution(double x, double tau, double a, double b) {
    double w = 0;
    int m, M = 3 + (int)(8 * sqrt(tau)); /* images beyond ~8 kernel widths are < 1e-27 */
    for (m = -M; m <= M; ++m) {
        w += image_piece(x, tau, 2 * m, 2 * m + 1, a - 2 * m * b, b);     /* f(s - 2m) */
        w += image_piece(x, tau, 2 * m - 1, 2 * m, -(a + 2 * m * b), b);  /* -f(2m - s) */
    }
    return w;
}

/* Chebyshev collocation on [0,1]: points x_j = (1 - cos(pi j / N)) / 2, the
   second-derivative matrix restricted to the interior (Dirichlet ends), and
   Clenshaw-Curtis weights for the integral. */
typedef struct cheb {
    int N, n;       /* degree, interior unknowns N-1 */
    double *x;      /* N+1 points */
    double *d2;     /* n x n, row-major */
    double *w;      /* N+1 quadrature weights on [0,1] */
} cheb;

static void cheb_init(cheb *ch, int N) {
    int i, j, k, M = N + 1;
    double *t = malloc(sizeof(double) * M), *D = malloc(sizeof(double) * M * M);
    ch->N = N; ch->n = N - 1;
    ch->x = malloc(sizeof(double) * M);
    ch->w = malloc(sizeof(double) * M);
    ch->d2 = malloc(sizeof(double) * (N - 1) * (N - 1));
    for (j = 0; j < M; ++j) {
        t[j] = cos(M_PI * j / N);
        ch->x[j] = (1 - t[j]) / 2;
    }
    /* Trefethen's cheb: D_ij = (c_i/c_j)(-1)^(i+j)/(t_i - t_j), diagonal by row sums */
    for (i = 0; i < M; ++i) {
        double rs = 0;
        for (j = 0; j < M; ++j) {
            double ci = (i == 0 || i == N) ? 2 : 1, cj = (j == 0 || j == N) ? 2 : 1;
            if (i == j) continue;
            D[i * M + j] = ci / cj * ((i + j) % 2 ? -1.0 : 1.0) / (t[i] - t[j]);
            rs += D[i * M + j];
        }
        D[i * M + i] = -rs;
    }
    /* d^2/dx^2 = 4 d^2/dt^2 since x = (1 - t)/2 */
    for (i = 1; i < N; ++i)
        for (j = 1; j < N; ++j) {
            double s = 0;
            for (k = 0; k < M; ++k) s += D[i * M + k] * D[k * M + j];
            ch->d2[(i - 1) * (N - 1) + (j - 1)] = 4 * s;
        }
    /* Clenshaw-Curtis (Trefethen's clencurt), N even, halved for [0,1] */
    for (j = 0; j < M; ++j) ch->w[j] = 0;
    ch->w[0] = ch->w[N] = 0.5 / ((double)N * N - 1);
    for (j = 1; j < N; ++j) {
        double v = 1, th = M_PI * j / N;
        for (k = 1; k < N / 2; ++k) v -= 2 * cos(2 * k * th) / (4.0 * k * k - 1);
        v -= cos(N * th) / ((double)N * N - 1);
        ch->w[j] = 0.5 * 2 * v / N;
    }
    free(t);
    free(D);
}

static void cheb_free(cheb *ch) { free(ch->x); free(ch->w); free(ch->d2); }

static int mol_rhs(double t, const double y[], double f[], void *params) {
    const cheb *ch = params;
    int i, j, n = ch->n;
    (void)t;
    for (i = 0; i < n; ++i) {
        double s = 0;
        for (j = 0; j < n; ++j) s += ch->d2[i * n + j] * y[j];
        f[i] = s;
    }
    return GSL_SUCCESS;
}

static int mol_jac(double t, const double y[], double *dfdy, double dfdt[], void *params) {
    const cheb *ch = params;
    int i, n = ch->n;
    (void)t; (void)y;
    memcpy(dfdy, ch->d2, sizeof(double) * n * n);
    for (i = 0; i < n; ++i) dfdt[i] = 0;
    return GSL_SUCCESS;
}

/* Method of lines for w_t = w_xx, w = 0 at the ends, w(x,0) = a + b x: starts
   at tau0 from the exact image solution (smooth there, unlike the initial
   step), integrates with msbdf to each taus[k] and stores the interior values
   in out[k * (N-1) + j-1] and the integral of w in integral[k]. */
static int mol_solve(int N, double tol, double a, double b, double tau0, int ntau,
                     const double *taus, double *out, double *integral) {
    cheb ch;
    gsl_odeiv2_system sys;
    gsl_odeiv2_driver *d;
    double *y, t = tau0;
    int j, k, st = GSL_SUCCESS;
    cheb_init(&ch, N);
    y = malloc(sizeof(double) * ch.n);
    for (j = 0; j < ch.n; ++j) y[j] = image_solution(ch.x[j + 1], tau0, a, b);
    sys.function = mol_rhs; sys.jacobian = mol_jac; sys.dimension = (size_t)ch.n; sys.params = &ch;
    d = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_msbdf, 1e-9, tol, tol);
    for (k = 0; k < ntau && st == GSL_SUCCESS; ++k) {
        double s = 0;
        st = gsl_odeiv2_driver_apply(d, &t, taus[k], y);
        for (j = 0; j < ch.n; ++j) {
            if (out) out[k * ch.n + j] = y[j];
            s += ch.w[j + 1] * y[j];
        }
        if (integral) integral[k] = s;
    }
    gsl_odeiv2_driver_free(d);
    free(y);
    cheb_free(&ch);
    return st;
}

/* eq. 6 re-implemented with GSL, smallest terms first. */
static double my_loss_series(double tau, int nterms) {
    double sum = 0;
    int m;
    for (m = nterms - 1; m >= 0; --m) {
        double k = 2.0 * m + 1;
        sum += gsl_sf_exp(-k * k * M_PI * M_PI * tau) / (k * k);
    }
    return 1 - 8 / (M_PI * M_PI) * sum;
}

/* ierfc with GSL; checked against quadrature below. */
static double my_ierfc(double x) { return gsl_sf_exp(-x * x) / sqrt(M_PI) - x * gsl_sf_erfc(x); }

/* Crank (4.20), derived here: for the sheet -h < x < h the images give
     C/C0 = sum_n (-1)^n [erfc(((2n+1)h - x)/(2 sqrt(Dt))) + erfc(((2n+1)h + x)/(2 sqrt(Dt)))],
   and integrating over x (d ierfc = -erfc) gives
     M_t/M_inf = 2 (sqrt(Dt)/h) [1/sqrt(pi) + 2 sum_n (-1)^n ierfc(n h / sqrt(Dt))].
   Our sheet has thickness 1, h = 1/2, tau = Dt: prefactor 4 sqrt(tau), argument
   n / (2 sqrt(tau)). scale = 2 is that argument; scale = 4 is the form the code's
   doc states, used only to explain a failure. */
static double my_loss_short_scaled(double tau, int nterms, double scale) {
    double s = 0, r = sqrt(tau);
    int n;
    for (n = nterms; n >= 1; --n) s += (n % 2 ? -1.0 : 1.0) * my_ierfc(n / (scale * r));
    return 4 * r * (1 / sqrt(M_PI) + 2 * s);
}
static double my_loss_short(double tau, int nterms) { return my_loss_short_scaled(tau, nterms, 2); }

static double erfc_f(double s, void *params) { (void)params; return gsl_sf_erfc(s); }

/* (i) cd_sheet_loss against the method of lines (c = 1 inside, 0 at the ends). */
static void test_sheet_loss_mol(void) {
    const double taus[] = {0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5};
    double I1[7], I2[7], I3[7];
    int k, s1, s2, s3;
    s1 = mol_solve(64, 1e-12, 1, 0, 1e-3, 7, taus, NULL, I1);
    s2 = mol_solve(96, 1e-12, 1, 0, 1e-3, 7, taus, NULL, I2);
    s3 = mol_solve(96, 1e-13, 1, 0, 1e-3, 7, taus, NULL, I3);
    CHECK(s1 == GSL_SUCCESS && s2 == GSL_SUCCESS && s3 == GSL_SUCCESS, "odeiv2 status %d %d %d",
          s1, s2, s3);
    for (k = 0; k < 7; ++k) {
        /* the reference converged: a finer grid and a tighter tolerance agree */
        CHECK_NEAR(I1[k], I2[k], 1e-10, "MOL reference: N = 64 vs 96");
        CHECK_NEAR(I2[k], I3[k], 1e-10, "MOL reference: tol 1e-12 vs 1e-13");
        CHECK(fabs(cd_sheet_loss(taus[k], 1e-14) - (1 - I3[k])) < 1e-8,
              "tau %g: cd_sheet_loss %.15f vs MOL %.15f", taus[k], cd_sheet_loss(taus[k], 1e-14), 1 - I3[k]);
    }
    /* the start of the MOL itself: quadrature of the image solution at tau0
       against Crank's short-time leading term 4 sqrt(tau/pi) (images negligible) */
    {
        double t0[1] = {1e-3}, I[1];
        mol_solve(96, 1e-13, 1, 0, 1e-3, 1, t0, NULL, I);
        CHECK_NEAR(1 - I[0], 4 * sqrt(1e-3 / M_PI), 1e-12, "image start at tau0");
    }
}

/* (ii) the short-time erfc series, and the switch inside cd_sheet_loss. */
static void test_sheet_loss_series(void) {
    gsl_integration_workspace *iw = gsl_integration_workspace_alloc(1000);
    gsl_function F;
    double xs[] = {0, 0.1, 0.5, 1, 2, 3};
    int i, bad_terms = 0, bad_short = 0, bad_loss = 0;
    double worst_terms = 0, worst_short = 0, worst_loss = 0;
    F.function = erfc_f; F.params = NULL;
    /* ierfc(x) = integral of erfc from x to infinity, by quadrature */
    for (i = 0; i < 6; ++i) {
        double q, err;
        gsl_integration_qagiu(&F, xs[i], 0, 1e-13, 1000, iw, &q, &err);
        CHECK_REL(my_ierfc(xs[i]), q, 1e-11, "my ierfc vs quadrature");
        CHECK_REL(cd_ierfc(xs[i]), q, 1e-11, "cd_ierfc vs quadrature");
    }
    gsl_integration_workspace_free(iw);
    /* Crank 4.20 (mine) vs eq. 6 in the code, 200 terms, tau in [0.001, 0.2] */
    for (i = 0; i <= 60; ++i) {
        double tau = 0.001 * pow(200.0, i / 60.0), e = fabs(my_loss_short(tau, 40) - cd_sheet_loss_terms(tau, 200));
        if (e > worst_terms) worst_terms = e;
        bad_terms += !(e < 1e-12);
    }
    CHECK(bad_terms == 0, "cd_sheet_loss_terms vs Crank 4.20 (GSL): worst %.3g", worst_terms);
    /* the code's two series agree where both have converged, tau in [0.001, 0.5] */
    {
        double tau_worst = 0, code_short = 0;
        for (i = 0; i <= 60; ++i) {
            double tau = 0.001 * pow(500.0, i / 60.0);
            double e = fabs(cd_sheet_loss_short(tau, 60) - cd_sheet_loss_terms(tau, 200));
            if (e > worst_short) { worst_short = e; tau_worst = tau; }
            bad_short += !(e < 1e-12);
        }
        code_short = cd_sheet_loss_short(tau_worst, 60);
        CHECK(bad_short == 0,
              "cd_sheet_loss_short vs cd_sheet_loss_terms: %d of 61 tau off, worst %.3g at tau %g%s",
              bad_short, worst_short, tau_worst,
              fabs(code_short - my_loss_short_scaled(tau_worst, 60, 4)) < 1e-13
                  ? " [it equals the series with ierfc(n/(4 sqrt tau)); Crank 4.20 with half"
                    " thickness 1/2 needs ierfc(n/(2 sqrt tau))]" : "");
    }
    /* cd_sheet_loss on both sides of its switch (CD_SHEET_SHORT_TAU), and far out */
    {
        double tau_worst = 0;
        for (i = 0; i <= 80; ++i) {
            double tau = 1e-6 * pow(1e7, i / 80.0);
            double ref = tau < 0.02 ? my_loss_short(tau, 60) : my_loss_series(tau, 400);
            double e = fabs(cd_sheet_loss(tau, 1e-14) - ref);
            if (e > worst_loss) { worst_loss = e; tau_worst = tau; }
            bad_loss += !(e < 1e-13);
        }
        CHECK(bad_loss == 0, "cd_sheet_loss(tau, 1e-14) vs GSL series: %d of 81 tau off, worst %.3g at tau %g",
              bad_loss, worst_loss, tau_worst);
    }
    {
        double below = CD_SHEET_SHORT_TAU * (1 - 1e-6), above = CD_SHEET_SHORT_TAU * (1 + 1e-6);
        CHECK_NEAR(cd_sheet_loss(below, 1e-14), my_loss_series(below, 400), 1e-13, "just below the switch");
        CHECK_NEAR(cd_sheet_loss(above, 1e-14), my_loss_series(above, 400), 1e-13, "just above the switch");
    }
    CHECK_NEAR(cd_sheet_loss(0.01, 1e-6), my_loss_series(0.01, 400), 1e-6, "a loose tolerance is met");
    CHECK(cd_sheet_loss(0, 1e-14) == 0, "loss(0) = 0");
    CHECK(cd_sheet_loss(-1, 1e-14) == 0 && cd_sheet_loss_terms(-1, 5) == 0 && cd_sheet_loss_short(-1, 5) == 0 &&
              cd_sheet_profile(0.5, -1, 1, 0, 0, 5) == 1,
          "negative tau: nothing lost yet, the initial profile");
    CHECK(isnan(cd_sheet_loss(NAN, 1e-14)) && isnan(cd_sheet_loss_terms(NAN, 5)) &&
              isnan(cd_sheet_loss_short(NAN, 5)) && isnan(cd_sheet_profile(0.5, NAN, 1, 0, 0, 5)),
          "NaN tau gives NaN");
    CHECK_NEAR(cd_sheet_loss(10, 1e-14), 1.0, 1e-15, "loss(10) = 1");
}

/* f(tau) = loss - 1/2 for the Brent solver */
static double half_f(double tau, void *params) { (void)params; return my_loss_series(tau, 50) - 0.5; }

/* (iii) the half time. */
static void test_sheet_half_time(void) {
    const gsl_root_fsolver_type *T = gsl_root_fsolver_brent;
    gsl_root_fsolver *rs = gsl_root_fsolver_alloc(T);
    gsl_function F;
    double root = 0, lo = 0.01, hi = 0.2, p = M_PI * M_PI / 16, closed;
    int it = 0, st;
    F.function = half_f; F.params = NULL;
    gsl_root_fsolver_set(rs, &F, lo, hi);
    do {
        gsl_root_fsolver_iterate(rs);
        root = gsl_root_fsolver_root(rs);
        lo = gsl_root_fsolver_x_lower(rs);
        hi = gsl_root_fsolver_x_upper(rs);
        st = gsl_root_test_interval(lo, hi, 0, 1e-15);
    } while (st == GSL_CONTINUE && ++it < 200);
    gsl_root_fsolver_free(rs);
    CHECK(st == GSL_SUCCESS, "brent did not converge");
    CHECK_REL(cd_sheet_half_tau(), root, 1e-12, "cd_sheet_half_tau vs Brent root");
    CHECK_NEAR(cd_sheet_loss(cd_sheet_half_tau(), 1e-15), 0.5, 1e-14, "loss at the half time");
    closed = -gsl_sf_log(p - gsl_pow_int(p, 9) / 9) / (M_PI * M_PI);
    CHECK_REL(cd_sheet_half_tau_closed(), closed, 1e-14, "eq. 7 with the power 9");
    CHECK_REL(cd_sheet_half_tau_closed(), root, 1e-4, "eq. 7 is within 1e-4 of the root");
    CHECK(cd_sheet_half_tau_closed() > root, "eq. 7 is documented to lie above the root");
}

/* (iv) the tail bound really bounds what eq. 6 omits. */
static void test_sheet_tail(void) {
    const double taus[] = {1e-4, 1e-3, 0.01, 0.1};
    const int ns[] = {1, 2, 5, 10, 50};
    int a, b;
    for (a = 0; a < 4; ++a)
        for (b = 0; b < 5; ++b) {
            double omitted = 0, bound = cd_sheet_loss_tail(taus[a], ns[b]);
            int m;
            for (m = ns[b] + 20000; m >= ns[b]; --m) {
                double k = 2.0 * m + 1;
                omitted += 8 / (M_PI * M_PI) * gsl_sf_exp(-k * k * M_PI * M_PI * taus[a]) / (k * k);
            }
            CHECK(omitted <= bound, "tau %g, N %d: omitted %.17g > bound %.17g",
                  taus[a], ns[b], omitted, bound);
        }
    CHECK(cd_sheet_loss_tail(0, 3) == HUGE_VAL, "tail at tau = 0 is unbounded");
}

/* (v) the concentration profile (eq. 5, corrected). */
static void test_sheet_profile(void) {
    const double taus[] = {0.01, 0.05, 0.2};
    const double C0 = 0.6, C1 = 0.5, C2 = 0.2;
    const int N = 48;
    double *w1 = malloc(sizeof(double) * 3 * (N - 1)), *w2 = malloc(sizeof(double) * 3 * (2 * N - 1));
    int k, j, s1, s2;
    cheb ch;
    /* c = C1 + (C2 - C1) x + w, w = 0 at the ends, w(x,0) = C0 - C1 - (C2 - C1) x */
    s1 = mol_solve(N, 1e-13, C0 - C1, -(C2 - C1), 1e-3, 3, taus, w1, NULL);
    s2 = mol_solve(2 * N, 1e-13, C0 - C1, -(C2 - C1), 1e-3, 3, taus, w2, NULL);
    CHECK(s1 == GSL_SUCCESS && s2 == GSL_SUCCESS, "odeiv2 status %d %d", s1, s2);
    cheb_init(&ch, N);
    for (k = 0; k < 3; ++k) {
        double worst = 0, conv = 0, img = 0;
        for (j = 1; j < N; ++j) {
            double x = ch.x[j], ref = C1 + (C2 - C1) * x + w2[k * (2 * N - 1) + 2 * j - 1];
            double e = fabs(cd_sheet_profile(x, taus[k], C0, C1, C2, 200) - ref);
            if (e > worst) worst = e;
            /* the reference converged (point j of N is point 2j of 2N) */
            e = fabs(w1[k * (N - 1) + j - 1] - w2[k * (2 * N - 1) + 2 * j - 1]);
            if (e > conv) conv = e;
            /* and agrees with the image solution, an independent exact form */
            e = fabs(w2[k * (2 * N - 1) + 2 * j - 1] - image_solution(x, taus[k], C0 - C1, -(C2 - C1)));
            if (e > img) img = e;
        }
        CHECK(conv < 1e-10, "tau %g: MOL N vs 2N differ by %.3g", taus[k], conv);
        CHECK(img < 1e-10, "tau %g: MOL vs image solution differ by %.3g", taus[k], img);
        CHECK(worst < 1e-8, "tau %g: cd_sheet_profile vs MOL off by %.3g", taus[k], worst);
    }
    cheb_free(&ch);
    free(w1);
    free(w2);
    /* large tau: the linear profile; tau = 0 with many terms: C0 inside */
    for (j = 0; j <= 10; ++j) {
        double x = j / 10.0;
        CHECK_NEAR(cd_sheet_profile(x, 5.0, C0, C1, C2, 100), C1 + (C2 - C1) * x, 1e-14,
                   "tau = 5: linear profile");
    }
    CHECK_NEAR(cd_sheet_profile(0, 0.01, C0, C1, C2, 100), C1, 1e-14, "c = C1 at x = 0");
    CHECK_NEAR(cd_sheet_profile(1, 0.01, C0, C1, C2, 100), C2, 1e-14, "c = C2 at x = l");
    for (j = 1; j <= 3; ++j) {
        double x = j / 4.0, e10 = fabs(cd_sheet_profile(x, 0, C0, C1, C2, 10) - C0);
        double e = fabs(cd_sheet_profile(x, 0, C0, C1, C2, 20000) - C0);
        CHECK(e < 1e-4 && e < e10, "tau = 0, x = %g: |c - C0| = %.3g (10 terms: %.3g)", x, e, e10);
    }
}

/* ======================================================================== */
/* (f) the calibration D_m = sqrt(3) D_p                                      */
/* ======================================================================== */

/* Steps the sheet until M_t/M_inf passes 1/2; the half time by linear
   interpolation between the two steps around it. */
static double half_time(sheet *sh, double dt) {
    double m_inf = sheet_m_inf(sh), prev = 0, now = 0;
    int n = 0;
    while (now < 0.5 && n < 1000000) {
        prev = now;
        if (cd_step(&sh->s, CD_EULER, (cd_real)dt) != CD_OK) return NAN;
        now = sh->s.released / m_inf;
        ++n;
    }
    return dt * ((n - 1) + (0.5 - prev) / (now - prev));
}

static void test_calibration(void) {
    const double dps[] = {2, 6, 10, 50, 100};
    const int rows = 68;
    int k;
    for (k = 0; k < 5; ++k) {
        sheet sh;
        double th, l_cells = rows * sqrt(3.0), l_centres = (rows - 1) * sqrt(3.0), ratio;
        sheet_init(&sh, rows, 30, 1, 1.0, dps[k], 0.5, 0.2, 0.6);
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        th = half_time(&sh, sh.s.dt_max);
        /* l = the thickness of the rows' cells */
        ratio = cd_sheet_half_tau() * l_cells * l_cells / th / dps[k];
        CHECK(fabs(ratio / sqrt(3.0) - 1) < 0.005, "D_p %g: D_m/D_p = %.6f, not within 0.5%% of sqrt(3)",
              dps[k], ratio);
        /* l = the distance between the boundary rows' centres: ~2/(rows-1) low */
        ratio = cd_sheet_half_tau() * l_centres * l_centres / th / dps[k];
        CHECK(ratio >= sqrt(3.0) * (1 - 2.3 / (rows - 1)) && ratio <= sqrt(3.0) * (1 - 1.7 / (rows - 1)),
              "D_p %g, l between centres: D_m/D_p = %.6f, relative %.4f (expected about %.4f)", dps[k],
              ratio, ratio / sqrt(3.0) - 1, -2.02 / (rows - 1));
        sheet_free(&sh);
    }
}

/* ======================================================================== */
/* (g) statuses                                                              */
/* ======================================================================== */

/* A small valid system: a chain 0-1-2-3 plus 0-2, particle 3 fixed. */
typedef struct small {
    cd_real c[4], m[4], g[4], k_env[4], c_env[4];
    double work[128];
    unsigned char role[4];
    int li[4], lj[4];
    cd_system s;
} small;

static void small_init(small *t) {
    int i;
    const int a[4] = {0, 1, 2, 0}, b[4] = {1, 2, 3, 2};
    memset(t, 0, sizeof *t);
    for (i = 0; i < 4; ++i) {
        t->c[i] = (cd_real)(0.1 * (i + 1));
        t->m[i] = 2;
        t->g[i] = (cd_real)(1 + i);
        t->k_env[i] = 1;
        t->c_env[i] = 0;
        t->role[i] = i == 3 ? CD_FIXED : CD_FREE;
        t->li[i] = a[i];
        t->lj[i] = b[i];
    }
    t->s = cd_default_system();
    t->s.p.n = 4; t->s.p.c = t->c; t->s.p.measure = t->m; t->s.p.role = t->role;
    t->s.l.n = 4; t->s.l.i = t->li; t->s.l.j = t->lj; t->s.l.g = t->g;
    t->s.work = t->work; t->s.work_bytes = sizeof t->work;
}

/* cd_check (with *where) and cd_prepare (which must keep dt_max) on one fault. */
static void expect_fault(small *t, int status, long where, int prepare_too, const char *what) {
    long w = -99;
    int st, i, ok_same = 1;
    double dt = -1;
    cd_real c_copy[4];
    memcpy(c_copy, t->c, sizeof c_copy);
    CHECK(cd_work_bytes(&t->s, CD_EULER) <= sizeof t->work, "work size");
    st = cd_check(&t->s, &w);
    CHECK(st == status, "%s: cd_check gave %d (%s), expected %d", what, st, cd_status_message(st), status);
    CHECK(w == where, "%s: *where = %ld, expected %ld", what, w, where);
    for (i = 0; i < 4; ++i) ok_same &= memcmp(&c_copy[i], &t->c[i], sizeof(cd_real)) == 0;
    CHECK(ok_same, "%s: cd_check changed c", what);
    if (prepare_too) {
        t->s.dt_max = 0.125;
        st = cd_prepare(&t->s);
        CHECK(st == status, "%s: cd_prepare gave %d (%s), expected %d", what, st, cd_status_message(st), status);
        CHECK(t->s.dt_max == 0.125, "%s: failed cd_prepare changed dt_max", what);
        st = cd_stable_dt(&t->s, &dt);
        CHECK(st == status && dt == -1, "%s: cd_stable_dt gave %d and wrote %g", what, st, dt);
    }
}

static void test_statuses(void) {
    small t;
    long w;
    cd_real c_copy[4];
    double work_copy[128];

    /* a valid system passes */
    small_init(&t);
    CHECK(cd_check(&t.s, &w) == CD_OK && w == -1, "valid system: cd_check OK, where -1");

    /* stepping: not prepared, then dt too large, negative, NaN, inf */
    small_init(&t);
    CHECK(cd_step(&t.s, CD_EULER, 0.01) == CD_ERR_NOT_PREPARED, "step before cd_prepare");
    CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
    /* Gershgorin by hand: particle 0 has g 1 + 4, particle 1 g 1 + 2, particle 2 g 2 + 3 + 4 */
    CHECK_REL(t.s.dt_max, 2.0 / 9.0, 1e-15, "dt_max by hand");
    t.s.released = 0.375;
    memcpy(c_copy, t.c, sizeof c_copy);
    {
        int i;
        for (i = 0; i < 128; ++i) t.work[i] = -1000 - i;
    }
    memcpy(work_copy, t.work, sizeof work_copy);
    {
        const double above[3] = {nextafter(t.s.dt_max, HUGE_VAL), t.s.dt_max * 2, HUGE_VAL};
        const int expect[3] = {CD_ERR_UNSTABLE, CD_ERR_UNSTABLE, CD_ERR_INVALID_ARGUMENT};
        const double bad[2] = {-1e-3, NAN};
        int i;
        for (i = 0; i < 3; ++i) {
            int st = cd_step(&t.s, CD_EULER, above[i]);
            CHECK(st == expect[i], "dt %.17g: status %d (%s)", (double)above[i], st, cd_status_message(st));
        }
        for (i = 0; i < 2; ++i) {
            int st = cd_step(&t.s, CD_EULER, bad[i]);
            CHECK(st == CD_ERR_INVALID_ARGUMENT, "dt %g: status %d", (double)bad[i], st);
        }
    }
    CHECK(memcmp(c_copy, t.c, sizeof c_copy) == 0, "a refused step changed c");
    CHECK(memcmp(work_copy, t.work, sizeof work_copy) == 0, "a refused step wrote into work");
    CHECK(t.s.released == 0.375, "a refused step changed released");
    CHECK(cd_step(&t.s, (cd_method)7, t.s.dt_max) == CD_ERR_BAD_METHOD, "unknown method");
    {   /* the work block: missing, one byte short, misaligned */
        size_t need = cd_work_bytes(&t.s, CD_EULER);
        t.s.work = NULL;
        CHECK(cd_step(&t.s, CD_EULER, t.s.dt_max) == CD_ERR_WORK_SIZE, "work NULL");
        t.s.work = t.work; t.s.work_bytes = need - 1;
        CHECK(cd_step(&t.s, CD_EULER, t.s.dt_max) == CD_ERR_WORK_SIZE, "work one byte short");
        t.s.work = (char *)t.work + 4; t.s.work_bytes = need;
        CHECK(cd_step(&t.s, CD_EULER, t.s.dt_max) == CD_ERR_INVALID_ARGUMENT, "work misaligned");
        t.s.work = t.work; t.s.work_bytes = sizeof t.work;
        CHECK(memcmp(c_copy, t.c, sizeof c_copy) == 0, "a refused step changed c");
    }
    /* the refused steps left nothing behind: a valid step now equals one on a fresh copy */
    {
        double released;
        small u;
        small_init(&u);
        cd_prepare(&u.s);
        CHECK(cd_step(&u.s, CD_EULER, u.s.dt_max) == CD_OK, "fresh step");
        CHECK(cd_step(&t.s, CD_EULER, t.s.dt_max) == CD_OK, "step after refusals");
        CHECK(memcmp(u.c, t.c, sizeof u.c) == 0, "refusals changed the next step's result");
        released = t.s.released - 0.375;
        CHECK(released == u.s.released, "released after refusals %.17g vs %.17g", released, u.s.released);
        CHECK(cd_step(&t.s, CD_EULER, 0) == CD_OK, "dt = 0 is allowed");
    }

    /* cd_check faults, one at a time */
    small_init(&t); t.lj[2] = 4;  expect_fault(&t, CD_ERR_INDEX_RANGE, 2, 1, "index n");
    small_init(&t); t.li[1] = -1; expect_fault(&t, CD_ERR_INDEX_RANGE, 1, 1, "index -1");
    small_init(&t); t.lj[3] = 0;  expect_fault(&t, CD_ERR_SELF_LINK, 3, 1, "self link");
    small_init(&t); t.li[3] = 0; t.lj[3] = 1; expect_fault(&t, CD_ERR_DUPLICATE_LINK, 3, 0, "duplicate (a,b),(a,b)");
    small_init(&t); t.li[3] = 1; t.lj[3] = 0; expect_fault(&t, CD_ERR_DUPLICATE_LINK, 3, 0, "duplicate (a,b),(b,a)");
    small_init(&t); t.li[3] = 3; t.lj[3] = 2; expect_fault(&t, CD_ERR_DUPLICATE_LINK, 3, 0, "duplicate (2,3),(3,2)");
    small_init(&t); t.li[2] = 1; t.lj[2] = 0; expect_fault(&t, CD_ERR_DUPLICATE_LINK, 2, 0, "duplicate, not the last link");
    small_init(&t); t.g[1] = -1;  expect_fault(&t, CD_ERR_NEGATIVE_CONDUCTANCE, 1, 1, "negative g");
    small_init(&t); t.s.l.g = NULL; t.s.l.g_all = -2;
    expect_fault(&t, CD_ERR_NEGATIVE_CONDUCTANCE, -1, 1, "negative g_all");
    small_init(&t); t.m[2] = -1;  expect_fault(&t, CD_ERR_BAD_MEASURE, 2, 1, "negative measure");
    small_init(&t); t.m[1] = 0;   expect_fault(&t, CD_ERR_BAD_MEASURE, 1, 1, "zero measure");
    small_init(&t); t.s.p.measure = NULL; t.s.p.measure_all = 0;
    expect_fault(&t, CD_ERR_BAD_MEASURE, 0, 1, "zero measure_all");
    small_init(&t); t.c[2] = (cd_real)NAN; expect_fault(&t, CD_ERR_NON_FINITE, 2, 0, "NaN concentration");
    small_init(&t); t.c[0] = (cd_real)-HUGE_VAL; expect_fault(&t, CD_ERR_NON_FINITE, 0, 0, "-inf concentration");
    small_init(&t); t.m[1] = (cd_real)NAN; expect_fault(&t, CD_ERR_NON_FINITE, 1, 1, "NaN measure");
    small_init(&t); t.m[3] = (cd_real)HUGE_VAL; expect_fault(&t, CD_ERR_NON_FINITE, 3, 1, "inf measure");
    small_init(&t); t.g[0] = (cd_real)NAN; expect_fault(&t, CD_ERR_NON_FINITE, 0, 1, "NaN g");
    small_init(&t); t.g[3] = (cd_real)HUGE_VAL; expect_fault(&t, CD_ERR_NON_FINITE, 3, 1, "inf g");
    small_init(&t); t.s.l.g = NULL; t.s.l.g_all = (cd_real)NAN;
    expect_fault(&t, CD_ERR_NON_FINITE, -1, 1, "NaN g_all");
    small_init(&t); t.role[1] = 7; expect_fault(&t, CD_ERR_BAD_ROLE, 1, 1, "bad role");
    small_init(&t); t.role[2] = CD_EXPOSED; expect_fault(&t, CD_ERR_NO_ENVIRONMENT, 2, 1, "exposed, no k_env/c_env");
    small_init(&t); t.role[2] = CD_EXPOSED; t.s.p.k_env = t.k_env;
    expect_fault(&t, CD_ERR_NO_ENVIRONMENT, 2, 1, "exposed, no c_env");
    small_init(&t); t.role[2] = CD_EXPOSED; t.s.p.c_env = t.c_env;
    expect_fault(&t, CD_ERR_NO_ENVIRONMENT, 2, 1, "exposed, no k_env");
    small_init(&t); t.role[2] = CD_EXPOSED; t.s.p.k_env = t.k_env; t.s.p.c_env = t.c_env; t.k_env[2] = -1;
    expect_fault(&t, CD_ERR_NEGATIVE_CONDUCTANCE, 2, 1, "negative k_env");
    small_init(&t); t.role[2] = CD_EXPOSED; t.s.p.k_env = t.k_env; t.s.p.c_env = t.c_env; t.k_env[2] = (cd_real)NAN;
    expect_fault(&t, CD_ERR_NON_FINITE, 2, 1, "NaN k_env");
    small_init(&t); t.role[2] = CD_EXPOSED; t.s.p.k_env = t.k_env; t.s.p.c_env = t.c_env; t.c_env[2] = (cd_real)NAN;
    expect_fault(&t, CD_ERR_NON_FINITE, 2, 0, "NaN c_env");
    small_init(&t); t.s.p.c = NULL; expect_fault(&t, CD_ERR_INVALID_ARGUMENT, -1, 1, "c NULL");
    small_init(&t); t.s.l.j = NULL; expect_fault(&t, CD_ERR_INVALID_ARGUMENT, -1, 1, "link j NULL");
    small_init(&t); t.s.p.n = -1; expect_fault(&t, CD_ERR_INVALID_ARGUMENT, -1, 1, "n < 0");
    small_init(&t);
    t.s.work = NULL;
    CHECK(cd_check(&t.s, &w) == CD_ERR_WORK_SIZE && w == -1, "cd_check without work");
    t.s.work = t.work;
    CHECK(cd_check(NULL, &w) == CD_ERR_INVALID_ARGUMENT, "cd_check(NULL)");
    CHECK(cd_check(&t.s, NULL) == CD_OK, "where may be NULL");

    /* duplicates in a big system with exactly cd_work_bytes(Euler) bytes, heap-allocated (ASan) */
    {
        sheet sh;
        int st, k = 5000;
        void *iw;
        sheet_init(&sh, 68, 30, 0, 1.0, 6.0, 0.5, 0.2, 0.6);
        sh.s.work_bytes = cd_work_bytes(&sh.s, CD_EULER);
        sh.s.work = iw = malloc(sh.s.work_bytes);
        st = cd_check(&sh.s, &w);
        CHECK(st == CD_OK && w == -1, "paper sheet passes cd_check (%d, %ld)", st, w);
        sh.li[k] = sh.lj[100]; sh.lj[k] = sh.li[100]; /* link 5000 repeats link 100, reversed */
        st = cd_check(&sh.s, &w);
        CHECK(st == CD_ERR_DUPLICATE_LINK && w == k, "big duplicate: %d, where %ld", st, w);
        free(iw);
        sheet_free(&sh);
    }

    /* messages: one per status, all distinct; unknown statuses get one too */
    {
        int i, j, n = 0, codes[32];
        const int unknown[] = {1, -22, 12345, -1000000};
        for (i = 0; i >= CD_ERR_HOOK; --i) codes[n++] = i;
        CHECK(n == 22, "22 statuses (%d)", n);
        for (i = 0; i < n; ++i) {
            const char *m = cd_status_message(codes[i]);
            CHECK(m && m[0], "status %d: no message", codes[i]);
            for (j = 0; j < i; ++j)
                CHECK(strcmp(m, cd_status_message(codes[j])) != 0, "statuses %d and %d share a message",
                      codes[i], codes[j]);
        }
        for (i = 0; i < 4; ++i) {
            const char *m = cd_status_message(unknown[i]);
            int distinct = m && m[0];
            for (j = 0; distinct && j < n; ++j) distinct = strcmp(m, cd_status_message(codes[j])) != 0;
            CHECK(distinct, "unknown status %d: \"%s\"", unknown[i], m ? m : "(null)");
        }
    }
}

/* Degenerate sizes, and the stability limit of the hexagonal lattice. */
static void test_edge_cases(void) {
    cd_system s = cd_default_system();
    cd_real c1[1] = {0.7};
    double w1[64];
    const double dps[] = {2, 6, 10, 50, 100, 0.1};
    int k;
    long w;
    /* zero particles, zero links: no work block needed */
    CHECK(cd_work_bytes(&s, CD_RKL2) == 0, "empty: no work");
    CHECK(cd_prepare(&s) == CD_OK, "empty: prepare");
    CHECK(cd_check(&s, &w) == CD_OK, "empty: check");
    CHECK(cd_step(&s, CD_EULER, 1.0) == CD_OK, "empty: step");
    CHECK(s.released == 0 && held_of(&s) == 0, "empty: nothing happens");
    s.p.n = -3;
    CHECK(cd_work_bytes(&s, CD_EULER) == 0, "work size for n < 0");
    s.p.n = 17;
    CHECK(cd_work_bytes(&s, CD_EULER) >= 17 * sizeof(cd_real), "work holds n reals");
    CHECK(cd_work_bytes(&s, (cd_method)9) == 0, "work size for an unknown method");
    CHECK(cd_work_bytes(NULL, CD_EULER) == 0, "work size of no system");
    /* one particle, no links: nothing limits dt */
    s.p.n = 1; s.p.c = c1;
    s.work = w1; s.work_bytes = sizeof w1;
    CHECK(cd_prepare(&s) == CD_OK, "one particle: prepare");
    CHECK(s.dt_max == (cd_real)HUGE_VAL, "one particle: dt_max %g, expected HUGE_VAL", (double)s.dt_max);
    CHECK(cd_step(&s, CD_EULER, 1e6) == CD_OK && c1[0] == (cd_real)0.7, "one particle steps, unchanged");
    /* one exposed particle, no links: dt_max = m / k_env, and it relaxes to c_env */
    {
        cd_real m1[1] = {3.0}, k1[1] = {2.0}, e1[1] = {0.1};
        unsigned char r1[1] = {CD_EXPOSED};
        s.p.measure = m1; s.p.role = r1; s.p.k_env = k1; s.p.c_env = e1;
        CHECK(cd_prepare(&s) == CD_OK, "exposed particle: prepare");
        CHECK_REL(s.dt_max, 3.0 / 2.0, 1e-15, "exposed particle: dt_max = m / k_env");
        CHECK(cd_step(&s, CD_EULER, 0.75) == CD_OK, "exposed particle: step");
        CHECK_NEAR(c1[0], 0.7 - 0.75 * 2.0 * (0.7 - 0.1) / 3.0, 1e-15, "exposed particle: c");
        CHECK_NEAR(s.released, 0.75 * 2.0 * (0.7 - 0.1), 1e-15, "exposed particle: released");
        CHECK_NEAR(held_of(&s) + s.released, 3.0 * 0.7, 1e-15, "exposed particle: budget");
    }
    /* cd_stable_dt on the interior hexagonal lattice: A / (6 D_p) */
    for (k = 0; k < 6; ++k) {
        sheet sh;
        sheet_init(&sh, 20, 10, 1, 1.0, dps[k], 0.5, 0.2, 0.6);
        CHECK_REL(stable_dt(&sh.s), dem_hex_cell_area(1.0) / (6 * dps[k]), 1e-15,
                  "periodic: stable dt = A / (6 D_p)");
        sh.s.p.role = NULL; /* all free: the top and bottom rows (4 links) do not limit it */
        CHECK_REL(stable_dt(&sh.s), dem_hex_cell_area(1.0) / (6 * dps[k]), 1e-15,
                  "periodic, all free: stable dt = A / (6 D_p)");
        sheet_free(&sh);
        sheet_init(&sh, 20, 10, 0, 1.0, dps[k], 0.5, 0.2, 0.6);
        CHECK_REL(stable_dt(&sh.s), dem_hex_cell_area(1.0) / (6 * dps[k]), 1e-15,
                  "sealed: stable dt = A / (6 D_p)");
        sheet_free(&sh);
    }
}

/* ======================================================================== */
/* (h) exposure of a breaking sample                                          */
/* ======================================================================== */

/* Neighbours of particle i counted from the positions (disks at distance 2r),
   not from the link list. */
static int neighbours(const sheet *sh, int i) {
    int j, n = 0;
    for (j = 0; j < sh->np; ++j) {
        double dx = sh->x[j] - sh->x[i], dy = sh->y[j] - sh->y[i];
        n += j != i && dx * dx + dy * dy < 2.0001 * 2.0001;
    }
    return n;
}

/* The paper's rule from scratch: k_env = (6 - intact links) D_p, exposed
   where it is > 0. Returns how many particles differ from it. */
static int hex_rule_off(const sheet *sh, double dp) {
    int i, k, off = 0, *intact = calloc((size_t)sh->np, sizeof(int));
    for (k = 0; k < sh->nl; ++k)
        if (sh->g[k] != 0) { intact[sh->li[k]]++; intact[sh->lj[k]]++; }
    for (i = 0; i < sh->np; ++i) {
        double want = (6 - intact[i]) * dp;
        off += sh->k_env[i] != want || sh->role[i] != (want > 0 ? CD_EXPOSED : CD_FREE);
    }
    free(intact);
    return off;
}


/* Whether the steps read the rows cd_prepare built (0) or the link list (1),
   as its header records it; -1 without rows for the present views. */
static int rows_list(const cd_system *s) {
    const cd__rows *r = cd__rows_of(s);
    return r ? r->list : -1;
}

/* The largest place of the conductance copy any entry of the rows reads + 1. */
static size_t rows_copy_used(const cd_system *s) {
    const cd__rows *r = (const cd__rows *)s->work;
    const cd__run *runs = (const cd__run *)(const void *)((const char *)s->work + r->runs);
    const int *gof = (const int *)(const void *)((const char *)s->work + r->gof);
    size_t used = 0;
    int q, e;
    for (q = 0; q < r->nruns; ++q)
        for (e = 0; e < runs[q].d; ++e)
            if ((size_t)gof[runs[q].e0 + e] + (size_t)runs[q].len > used)
                used = (size_t)gof[runs[q].e0 + e] + (size_t)runs[q].len;
    return used;
}

/* The link rows give the link list's bits: Euler and RKL2 steps on a periodic
   hexagonal sheet with a conductance per link and a measure per particle,
   through the rows cd_prepare built and through the link list (the rows'
   header marked stale, which makes the steps read the list). Variants: the
   packing as built (each link's conductance stored once, in planes: the copy
   holds fewer than links + particles reals); a duplicate of link 0 with
   another conductance (two links on one place of a plane: every entry its
   own copy, 2 links reals); every other link with i and j swapped (mixed
   sides in the runs). The budgets agree too, and stay within round-off of
   the initial content. */
/* The link rows keep 1 / measure from cd_prepare: a new value in the same
   measure array takes effect at the next cd_prepare (THE LINK KERNEL). Before
   it, a step equals, bit for bit, the step of a twin whose measure did not
   change; after it, the step keeps the budget sum m c with the new measures. */
typedef struct tri_sys { cd_real c[3], m[3], g[3]; int li[3], lj[3]; cd_system s; void *w; } tri_sys;
static void tri_init(tri_sys *t) {
    static const int li[3] = {0, 1, 2}, lj[3] = {1, 2, 0};
    int k;
    memset(t, 0, sizeof *t);
    for (k = 0; k < 3; ++k) {
        t->c[k] = (cd_real)(0.3 + 0.4 * k); t->m[k] = (cd_real)(0.5 + 0.25 * k); t->g[k] = 2;
        t->li[k] = li[k]; t->lj[k] = lj[k];
    }
    t->s = cd_default_system();
    t->s.p.n = 3; t->s.p.c = t->c; t->s.p.measure = t->m;
    t->s.l.n = 3; t->s.l.i = t->li; t->s.l.j = t->lj; t->s.l.g = t->g;
    t->s.work_bytes = cd_work_bytes(&t->s, CD_EULER);
    t->w = calloc(1, t->s.work_bytes + 64);
    t->s.work = t->w;
}
static double tri_held(const tri_sys *t) {
    return (double)t->m[0] * (double)t->c[0] + (double)t->m[1] * (double)t->c[1] + (double)t->m[2] * (double)t->c[2];
}
static void test_measures_after_prepare(void) {
    tri_sys a, b;
    double dt, h0;
    tri_init(&a); tri_init(&b);
    CHECK(cd_prepare(&a.s) == CD_OK && cd_prepare(&b.s) == CD_OK, "prepare");
    dt = 0.5 * a.s.dt_max;
    a.m[1] = (cd_real)0.6; /* b keeps 0.75 */
    CHECK(cd_step(&a.s, CD_EULER, dt) == CD_OK && cd_step(&b.s, CD_EULER, dt) == CD_OK, "steps");
    CHECK(memcmp(a.c, b.c, sizeof a.c) == 0, "before cd_prepare the step uses the prepared measures");
    CHECK(cd_prepare(&a.s) == CD_OK, "prepare again");
    h0 = tri_held(&a);
    CHECK(cd_step(&a.s, CD_EULER, 0.5 * a.s.dt_max) == CD_OK, "step after prepare");
    CHECK(fabs(tri_held(&a) - h0) <= 4 * DBL_EPSILON * h0 || sizeof(cd_real) < sizeof(double),
          "after cd_prepare the budget holds with the new measures: %.17g -> %.17g", h0, tri_held(&a));
    CHECK(memcmp(a.c, b.c, sizeof a.c) != 0, "and the step differs from the twin's");
    free(a.w); free(b.w);
}

static void test_rows_same_bits(void) {
    static const cd_method methods[2] = {CD_EULER, CD_RKL2};
    int variant, m;
    for (variant = 0; variant < 3; ++variant)
        for (m = 0; m < 2; ++m) {
            sheet sh[2];
            int v, k, step, ok = 1;
            double held0 = 0;
            for (v = 0; v < 2; ++v) {
                sheet_init(&sh[v], 12, 40, 1, 1.0, 6.0, 0.5, 0.2, 0.6);
                lcg_state = 777u;
                for (k = 0; k < sh[v].np; ++k) sh[v].m[k] = (cd_real)(sh[v].area * (0.9 + 0.2 * lcg_uniform()));
                for (k = 0; k < sh[v].nl; ++k) sh[v].g[k] = (cd_real)(6.0 * (0.5 + lcg_uniform()));
                if (variant == 1) {
                    sh[v].li[sh[v].nl - 1] = sh[v].li[0];
                    sh[v].lj[sh[v].nl - 1] = sh[v].lj[0];
                    sh[v].g[sh[v].nl - 1] = sh[v].g[0] * (cd_real)0.75;
                }
                for (k = 0; variant == 2 && k < sh[v].nl; k += 2) {
                    int t = sh[v].li[k];
                    sh[v].li[k] = sh[v].lj[k];
                    sh[v].lj[k] = t;
                }
                sh[v].s.l.g = sh[v].g;
                CHECK(cd_prepare(&sh[v].s) == CD_OK, "variant %d: prepare", variant);
            }
            held0 = held_of(&sh[0].s);
            if (variant == 0)
                CHECK(rows_copy_used(&sh[0].s) < (size_t)(sh[0].nl + sh[0].np), "planes: %zu reals for %d links",
                      rows_copy_used(&sh[0].s), sh[0].nl);
            if (variant == 1)
                CHECK(rows_copy_used(&sh[0].s) == 2 * (size_t)sh[0].nl, "duplicate: %zu reals for %d links",
                      rows_copy_used(&sh[0].s), sh[0].nl);
            if (variant == 2) ((cd__rows *)sh[0].s.work)->list = 0; /* mixed sides: short runs, the rows forced */
            CHECK(rows_list(&sh[0].s) == 0, "variant %d: the steps read the rows", variant);
            ((cd__rows *)sh[1].s.work)->magic = 0;
            for (step = 0; step < 5; ++step)
                for (v = 0; v < 2; ++v)
                    ok &= cd_step(&sh[v].s, methods[m], (m ? 3 : 1) * sh[v].s.dt_max) == CD_OK;
            CHECK(ok, "variant %d, %s: steps", variant, m ? "RKL2" : "Euler");
            CHECK(memcmp(sh[0].c, sh[1].c, sizeof(cd_real) * (size_t)sh[0].np) == 0 &&
                      sh[0].s.released == sh[1].s.released && sh[0].s.rounding == sh[1].s.rounding,
                  "variant %d, %s: the rows' steps differ from the link list's", variant, m ? "RKL2" : "Euler");
            CHECK(fabs(held_of(&sh[0].s) + sh[0].s.released - sh[0].s.rounding - held0) <=
                      (sizeof(cd_real) < sizeof(double) ? 1e-6 : 1e-13) * held0,
                  "variant %d, %s: budget off by %.3g", variant, m ? "RKL2" : "Euler",
                  (held_of(&sh[0].s) + sh[0].s.released - sh[0].s.rounding - held0) / held0);
            sheet_free(&sh[0]);
            sheet_free(&sh[1]);
        }
}

/* A random 3D packing: n points uniform in the unit cube, a link between every
   two closer than rc (about 10 per point), listed by first particle as the
   packers list them; a conductance per link and a measure per particle (or
   neither: uniform), the points below z = 0.05 fixed. */
typedef struct rnd_pack {
    int n, nl;
    double *x;
    int *li, *lj;
    cd_real *c, *m, *g;
    unsigned char *role;
    cd_system s;
} rnd_pack;
static void rnd_init(rnd_pack *p, int n, int per_link) {
    const double rc = cbrt(10.0 / (n * 4.18879));
    int a, b, cap = 16 * n;
    memset(p, 0, sizeof *p);
    p->n = n;
    p->x = malloc(sizeof(double) * 3 * (size_t)n);
    p->li = malloc(sizeof(int) * (size_t)cap);
    p->lj = malloc(sizeof(int) * (size_t)cap);
    p->g = malloc(sizeof(cd_real) * (size_t)cap);
    p->c = malloc(sizeof(cd_real) * (size_t)n);
    p->m = malloc(sizeof(cd_real) * (size_t)n);
    p->role = malloc((size_t)n);
    lcg_state = 2718u;
    for (a = 0; a < 3 * n; ++a) p->x[a] = lcg_uniform();
    for (a = 0; a < n; ++a)
        for (b = a + 1; b < n; ++b) {
            double dx = p->x[3 * a] - p->x[3 * b], dy = p->x[3 * a + 1] - p->x[3 * b + 1];
            double dz = p->x[3 * a + 2] - p->x[3 * b + 2];
            if (dx * dx + dy * dy + dz * dz < rc * rc && p->nl < cap) {
                p->li[p->nl] = a; p->lj[p->nl] = b;
                p->g[p->nl] = (cd_real)(0.5 + lcg_uniform());
                p->nl++;
            }
        }
    for (a = 0; a < n; ++a) {
        p->c[a] = (cd_real)(0.2 + 0.6 * lcg_uniform());
        p->m[a] = (cd_real)(0.9 + 0.2 * lcg_uniform());
        p->role[a] = p->x[3 * a + 2] < 0.05 ? CD_FIXED : CD_FREE;
    }
    p->s = cd_default_system();
    p->s.p.n = n; p->s.p.c = p->c; p->s.p.role = p->role;
    p->s.p.measure = per_link ? p->m : NULL;
    p->s.l.n = p->nl; p->s.l.i = p->li; p->s.l.j = p->lj;
    p->s.l.g = per_link ? p->g : NULL;
    work_for(&p->s);
}
static void rnd_free(rnd_pack *p) {
    free(p->x); free(p->li); free(p->lj); free(p->g); free(p->c); free(p->m); free(p->role); free(p->s.work);
}

/* cd_prepare's layout choice (THE LINK KERNEL): the hexagonal sheets' long runs
   keep the rows; a random 3D packing (runs of one particle) and a sheet whose
   particles are numbered at random take the link list. */
static void test_rows_choice(void) {
    sheet sh;
    rnd_pack p;
    int *perm, k, st;
    sheet_init(&sh, 68, 30, 0, 1.0, 6.0, 0.5, 0.2, 0.6);
    st = cd_prepare(&sh.s);
    CHECK(st == CD_OK && rows_list(&sh.s) == 0, "the paper's sheet: rows (%d)", rows_list(&sh.s));
    sh.s.l.g = sh.g;
    st = cd_prepare(&sh.s);
    CHECK(st == CD_OK && rows_list(&sh.s) == 0, "per link: rows (%d)", rows_list(&sh.s));
    perm = malloc(sizeof(int) * (size_t)sh.np);
    for (k = 0; k < sh.np; ++k) perm[k] = k;
    lcg_state = 31u;
    for (k = sh.np - 1; k > 0; --k) {
        int j = (int)(lcg_uniform() * (k + 1)), t = perm[k];
        perm[k] = perm[j < k ? j : k];
        perm[j < k ? j : k] = t;
    }
    for (k = 0; k < sh.nl; ++k) { sh.li[k] = perm[sh.li[k]]; sh.lj[k] = perm[sh.lj[k]]; }
    st = cd_prepare(&sh.s);
    CHECK(st == CD_OK && rows_list(&sh.s) == 1, "numbered at random: the list (%d)", rows_list(&sh.s));
    free(perm);
    sheet_free(&sh);
    sheet_init(&sh, 12, 40, 1, 1.0, 6.0, 0.5, 0.2, 0.6);
    st = cd_prepare(&sh.s);
    CHECK(st == CD_OK && rows_list(&sh.s) == 0, "12 x 40 periodic: rows (%d)", rows_list(&sh.s));
    sheet_free(&sh);
    rnd_init(&p, 3000, 1);
    st = cd_prepare(&p.s);
    CHECK(st == CD_OK && rows_list(&p.s) == 1, "random 3D packing: the list (%d)", rows_list(&p.s));
    rnd_free(&p);
}

/* On a random 3D packing the layout cd_prepare chose (the list), the rows it
   built (forced: its header's choice cleared) and the link list (the header
   marked stale) step to the same bits: Euler steps, cd_advance, RKL2 and
   backward Euler, per link and uniform; 5000 points (two blocks). Then a new
   measure after cd_prepare: the chosen layout keeps the prepared 1 / measure,
   as the rows do (THE LINK KERNEL), and so differs from the stale list, which
   reads the new one. */
static void test_short_rows_same_bits(void) {
    int per_link, v, k, ok = 1, same = 1;
    for (per_link = 0; per_link < 2; ++per_link) {
        rnd_pack p[3];
        for (v = 0; v < 3; ++v) {
            rnd_init(&p[v], 5000, per_link);
            ok &= cd_prepare(&p[v].s) == CD_OK;
        }
        CHECK(ok && rows_list(&p[0].s) == 1, "per link %d: prepare, the list chosen", per_link);
        ((cd__rows *)p[1].s.work)->list = 0;
        ((cd__rows *)p[2].s.work)->magic = 0;
        for (k = 0; k < 12; ++k) {
            static const cd_method meth[4] = {CD_EULER, CD_EULER, CD_RKL2, CD_BACKWARD_EULER};
            for (v = 0; v < 3; ++v) {
                double dt = k % 4 == 1 ? 0 : (k % 4 == 0 ? 1 : 3) * p[v].s.dt_max;
                ok &= (k % 4 == 1 ? cd_advance(&p[v].s, CD_EULER, 4.5 * p[v].s.dt_max)
                                  : cd_step(&p[v].s, meth[k % 4], dt)) == CD_OK;
            }
            for (v = 1; v < 3; ++v)
                same &= memcmp(p[0].c, p[v].c, sizeof(cd_real) * (size_t)p[0].n) == 0 &&
                        p[0].s.released == p[v].s.released && p[0].s.rounding == p[v].s.rounding;
        }
        CHECK(ok, "per link %d: steps", per_link);
        CHECK(same, "per link %d: the chosen layout, the rows and the list differ", per_link);
        if (per_link) {
            for (v = 0; v < 3; ++v) {
                p[v].m[17] = (cd_real)1.5;
                ok &= cd_step(&p[v].s, CD_EULER, p[v].s.dt_max) == CD_OK;
            }
            CHECK(ok && memcmp(p[0].c, p[1].c, sizeof(cd_real) * (size_t)p[0].n) == 0,
                  "a new measure before cd_prepare: the chosen layout as the rows");
            CHECK(memcmp(p[0].c, p[2].c, sizeof(cd_real) * (size_t)p[0].n) != 0,
                  "a new measure before cd_prepare: the stale list reads it");
        }
        for (v = 0; v < 3; ++v) rnd_free(&p[v]);
    }
}

/* cd_open_links keeps the link rows cd_prepare built, its opened links' g set
   to 0 in place: the steps after each opening give the same bits, budgets and
   dt_max as the link list (the rows' header marked stale after each opening,
   so that the steps read the list and cd_open_links builds the rows anew).
   Six rounds of five openings (random links, per-side opening conductances),
   each followed by an Euler cd_advance of three sub-steps and one cd_step.
   Variants as test_rows_same_bits: planes; a duplicate of link nl / 2 (two
   free particles), which is opened and its duplicate not (its offset found
   twice in the row: the rows are built again); every other link with i and
   j swapped. */
static void test_open_rows_same_bits(void) {
    int variant;
    for (variant = 0; variant < 3; ++variant) {
        sheet sh[2];
        cd_exposure e[2];
        cd_real *oi = NULL, *oj = NULL;
        int v, k, round, ok = 1, same = 1, rows_read = 1, list[5];
        double held0;
        for (v = 0; v < 2; ++v) {
            sheet_init(&sh[v], 12, 40, 1, 1.0, 6.0, 0.5, 0.2, 0.6);
            lcg_state = 4242u;
            for (k = 0; k < sh[v].np; ++k) sh[v].m[k] = (cd_real)(sh[v].area * (0.9 + 0.2 * lcg_uniform()));
            for (k = 0; k < sh[v].nl; ++k) sh[v].g[k] = (cd_real)(6.0 * (0.5 + lcg_uniform()));
            if (variant == 1) { /* link nl / 2 joins two free particles */
                sh[v].li[sh[v].nl - 1] = sh[v].li[sh[v].nl / 2];
                sh[v].lj[sh[v].nl - 1] = sh[v].lj[sh[v].nl / 2];
            }
            for (k = 0; variant == 2 && k < sh[v].nl; k += 2) {
                int t = sh[v].li[k];
                sh[v].li[k] = sh[v].lj[k];
                sh[v].lj[k] = t;
            }
            if (!oi) {
                oi = malloc(sizeof(cd_real) * (size_t)sh[v].nl);
                oj = malloc(sizeof(cd_real) * (size_t)sh[v].nl);
                for (k = 0; k < sh[v].nl; ++k) { oi[k] = (cd_real)(3 * lcg_uniform()); oj[k] = (cd_real)(3 * lcg_uniform()); }
            }
            sh[v].s.l.g = sh[v].g; sh[v].s.p.k_env = sh[v].k_env; sh[v].s.p.c_env = sh[v].c_env;
            e[v] = cd_default_exposure();
            e[v].k_env = sh[v].k_env; e[v].role = sh[v].role; e[v].g = sh[v].g; e[v].open_i = oi; e[v].open_j = oj;
            ok &= cd_expose_surface(&sh[v].s, &e[v]) == CD_OK && cd_prepare(&sh[v].s) == CD_OK;
        }
        held0 = held_of(&sh[0].s);
        ((cd__rows *)sh[1].s.work)->magic = 0;
        lcg_state = 99u + (unsigned)variant;
        for (round = 0; round < 6; ++round) {
            for (k = 0; k < 5; ++k) list[k] = (int)(lcg_uniform() * sh[0].nl) % sh[0].nl;
            if (round == 0) list[0] = sh[0].nl / 2;
            for (v = 0; v < 2; ++v) {
                int opened = -1;
                ok &= cd_open_links(&sh[v].s, &e[v], list, 5, &opened) == CD_OK && opened > 0;
                if (v == 1) ((cd__rows *)sh[1].s.work)->magic = 0;
                if (v == 0 && variant == 2 && rows_list(&sh[0].s) == 1) ((cd__rows *)sh[0].s.work)->list = 0;
                if (v == 0) rows_read &= rows_list(&sh[0].s) == 0;
                ok &= cd_advance(&sh[v].s, CD_EULER, 2.5 * sh[v].s.dt_max) == CD_OK;
                ok &= cd_step(&sh[v].s, CD_EULER, sh[v].s.dt_max) == CD_OK;
            }
            same &= memcmp(sh[0].c, sh[1].c, sizeof(cd_real) * (size_t)sh[0].np) == 0 &&
                    sh[0].s.released == sh[1].s.released && sh[0].s.rounding == sh[1].s.rounding &&
                    sh[0].s.dt_max == sh[1].s.dt_max;
        }
        CHECK(ok, "variant %d: openings and steps", variant);
        CHECK(rows_read, "variant %d: the steps read the rows", variant);
        CHECK(same, "variant %d: after cd_open_links the rows' steps differ from the link list's", variant);
        CHECK(fabs(held_of(&sh[0].s) + sh[0].s.released - sh[0].s.rounding - held0) <=
                  (sizeof(cd_real) < sizeof(double) ? 1e-6 : 1e-13) * held0,
              "variant %d: budget off by %.3g", variant,
              (held_of(&sh[0].s) + sh[0].s.released - sh[0].s.rounding - held0) / held0);
        free(oi); free(oj);
        sheet_free(&sh[0]);
        sheet_free(&sh[1]);
    }
}

/* The arrays the exposure writes, for "nothing changed" checks. */
typedef struct exp_copy { cd_real *g, *k_env; unsigned char *role; double dt_max; } exp_copy;
static void exp_take(exp_copy *k, const sheet *sh) {
    memcpy(k->g, sh->g, sizeof(cd_real) * (size_t)sh->nl);
    memcpy(k->k_env, sh->k_env, sizeof(cd_real) * (size_t)sh->np);
    memcpy(k->role, sh->role, (size_t)sh->np);
    k->dt_max = sh->s.dt_max;
}
static int exp_same(const exp_copy *k, const sheet *sh) {
    return !memcmp(k->g, sh->g, sizeof(cd_real) * (size_t)sh->nl) &&
           !memcmp(k->k_env, sh->k_env, sizeof(cd_real) * (size_t)sh->np) && !memcmp(k->role, sh->role, (size_t)sh->np) &&
           k->dt_max == sh->s.dt_max;
}

static void test_exposure(void) {
    const double dp = 6;
    sheet sh;
    cd_exposure e = cd_default_exposure();
    exp_copy kc;
    cd_real *ks;
    double initial, fresh;
    int i, k, st, opened = -1, bad = 0, list[5];
    sheet_init(&sh, 12, 8, 0, 1.0, dp, 1, 1, 1);
    for (i = 0; i < sh.np; ++i) { sh.role[i] = CD_FREE; sh.c[i] = 1; }
    for (k = 0; k < sh.nl; ++k) sh.g[k] = (cd_real)dp;
    sh.s.l.g = sh.g; sh.s.p.k_env = sh.k_env; sh.s.p.c_env = sh.c_env;
    ks = malloc(sizeof(cd_real) * (size_t)sh.np);
    kc.g = malloc(sizeof(cd_real) * (size_t)sh.nl); kc.k_env = malloc(sizeof(cd_real) * (size_t)sh.np);
    kc.role = malloc((size_t)sh.np);

    /* the surface of the intact sample: (6 - neighbours) D_p */
    for (i = 0; i < sh.np; ++i) ks[i] = -1;
    st = cd_surface_from_coordination(&sh.s, 5, dp, ks);
    for (i = 0; i < sh.np; ++i) bad += ks[i] != -1;
    CHECK(st == CD_ERR_COORDINATION && bad == 0, "z = 5 below the interior's 6: %s, %d written",
          cd_status_message(st), bad);
    CHECK(cd_surface_from_coordination(&sh.s, 6, dp, ks) == CD_OK, "z = 6");
    for (i = 0, bad = 0; i < sh.np; ++i) bad += ks[i] != (6 - neighbours(&sh, i)) * dp;
    CHECK(bad == 0, "k_surface = (6 - neighbours) D_p: %d off", bad);
    CHECK(cd_surface_from_coordination(&sh.s, 12, dp, ks) == CD_OK, "z = 12");
    for (i = 0, bad = 0; i < sh.np; ++i) bad += ks[i] != (12 - neighbours(&sh, i)) * dp;
    CHECK(bad == 0, "k_surface = (12 - neighbours) D_p: %d off", bad);
    CHECK(cd_surface_from_coordination(&sh.s, 6, -1, ks) == CD_ERR_NEGATIVE_CONDUCTANCE &&
              cd_surface_from_coordination(&sh.s, 6, NAN, ks) == CD_ERR_NON_FINITE,
          "surface conductance: negative, NaN");
    cd_surface_from_coordination(&sh.s, 6, dp, ks);

    /* the intact sample exposed: the arrays must be the ones the views read */
    e.k_surface = ks; e.open_all = (cd_real)dp; e.k_env = sh.k_env; e.role = sh.role; e.g = sh.g;
    sh.s.p.c_env = NULL;
    exp_take(&kc, &sh);
    CHECK(cd_expose_surface(&sh.s, &e) == CD_ERR_NO_ENVIRONMENT && exp_same(&kc, &sh), "expose without c_env");
    sh.s.p.c_env = sh.c_env;
    sh.s.p.k_env = kc.k_env;
    CHECK(cd_expose_surface(&sh.s, &e) == CD_ERR_INVALID_ARGUMENT && exp_same(&kc, &sh), "expose, other k_env");
    sh.s.p.k_env = sh.k_env;
    CHECK(cd_expose_surface(&sh.s, &e) == CD_OK && sh.s.dt_max == 0, "expose: ok, dt_max reset");
    CHECK(hex_rule_off(&sh, dp) == 0, "the intact sample: %d particles off the hexagonal rule", hex_rule_off(&sh, dp));
    CHECK(cd_check(&sh.s, NULL) == CD_OK && cd_prepare(&sh.s) == CD_OK, "check and prepare");
    /* every non-fixed row sums to 6 D_p, links and faces alike */
    CHECK_REL(sh.s.dt_max, dem_hex_cell_area(1.0) / (6 * dp), 1e-15, "dt_max = A / (6 D_p)");

    /* opening bonds, one listed twice */
    initial = held_of(&sh.s);
    for (k = 0; k < 50; ++k) cd_step(&sh.s, CD_EULER, sh.s.dt_max);
    list[0] = 10; list[1] = 11; list[2] = 200; list[3] = 10; list[4] = sh.nl / 2;
    st = cd_open_links(&sh.s, &e, list, 5, &opened);
    CHECK(st == CD_OK && opened == 4, "open 4 links: %s, %d opened", cd_status_message(st), opened);
    CHECK(sh.g[10] == 0 && sh.g[11] == 0 && sh.g[200] == 0 && sh.g[sh.nl / 2] == 0, "opened links conduct nothing");
    CHECK(hex_rule_off(&sh, dp) == 0, "after opening: %d particles off the hexagonal rule", hex_rule_off(&sh, dp));
    fresh = sh.s.dt_max;
    CHECK(cd_prepare(&sh.s) == CD_OK && sh.s.dt_max == fresh, "dt_max as a fresh cd_prepare: %.17g vs %.17g", fresh,
          sh.s.dt_max);
    CHECK(cd_open_links(&sh.s, &e, list, 5, &opened) == CD_OK && opened == 0, "opening them again: %d", opened);
    for (k = 0; k < 50; ++k) cd_step(&sh.s, CD_EULER, sh.s.dt_max);
    CHECK(fabs(held_of(&sh.s) + sh.s.released - initial) < 1e-13 * initial, "budget across the opening");

    /* refusals change nothing */
    exp_take(&kc, &sh);
    list[0] = 20; list[1] = sh.nl;
    CHECK(cd_open_links(&sh.s, &e, list, 2, &opened) == CD_ERR_INDEX_RANGE && exp_same(&kc, &sh), "index nl");
    list[1] = 21;
    e.open_all = -1;
    CHECK(cd_open_links(&sh.s, &e, list, 2, &opened) == CD_ERR_NEGATIVE_CONDUCTANCE && exp_same(&kc, &sh),
          "negative opening conductance");
    e.open_all = (cd_real)1e308;
    st = cd_open_links(&sh.s, &e, list, 2, &opened);
    CHECK(st == CD_ERR_NON_FINITE && exp_same(&kc, &sh), "opening 1e308: %s", cd_status_message(st));
    e.open_all = (cd_real)dp;
    e.g = kc.g;
    CHECK(cd_open_links(&sh.s, &e, list, 2, &opened) == CD_ERR_INVALID_ARGUMENT && exp_same(&kc, &sh),
          "g not the array the links read");
    e.g = sh.g;

    /* per-side opening conductances (a cell-based model's numbers): each side
       gains its own, and the limit falls where they exceed the link's */
    {
        cd_real *oi = malloc(sizeof(cd_real) * (size_t)sh.nl), *oj = malloc(sizeof(cd_real) * (size_t)sh.nl);
        int a = sh.li[30], b = sh.lj[30];
        double ka = sh.k_env[a], kb = sh.k_env[b];
        for (k = 0; k < sh.nl; ++k) { oi[k] = (cd_real)(2 * dp); oj[k] = (cd_real)(3 * dp); }
        e.open_i = oi; e.open_j = oj;
        list[0] = 30;
        st = cd_open_links(&sh.s, &e, list, 1, &opened);
        CHECK(st == CD_OK && opened == 1 && sh.k_env[a] == ka + 2 * dp && sh.k_env[b] == kb + 3 * dp,
              "per side: %s, k_env %g %g", cd_status_message(st), sh.k_env[a], sh.k_env[b]);
        fresh = sh.s.dt_max;
        CHECK(cd_prepare(&sh.s) == CD_OK && sh.s.dt_max == fresh && fresh < dem_hex_cell_area(1.0) / (6 * dp),
              "the limit fell: %.17g", fresh);
        free(oi); free(oj);
    }
    free(ks); free(kc.g); free(kc.k_env); free(kc.role);
    sheet_free(&sh);
}

int main(void) {
    gsl_set_error_handler_off(); /* statuses are checked, not aborted on */
    RUN(test_step_by_hand);
    RUN(test_conservation);
    RUN(test_steady_state);
    RUN(test_discrete_exactness);
    RUN(test_sheet_loss_mol);
    RUN(test_sheet_loss_series);
    RUN(test_sheet_half_time);
    RUN(test_sheet_tail);
    RUN(test_sheet_profile);
    RUN(test_calibration);
    RUN(test_statuses);
    RUN(test_edge_cases);
    RUN(test_rows_choice);
    RUN(test_rows_same_bits);
    RUN(test_short_rows_same_bits);
    RUN(test_measures_after_prepare);
    RUN(test_open_rows_same_bits);
    RUN(test_exposure);
    return check_summary();
}
