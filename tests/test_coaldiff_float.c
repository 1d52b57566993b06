/* test_coaldiff_float.c - coaldiff.h built with CD_REAL float.

   Concentrations, measures and conductances are float; the budgets (held,
   released) are documented to be accumulated in double. Checks that the float
   build still conserves the amount (to float round-off) and still reproduces
   the calibration D_m = sqrt(3) D_p on the converged set-up.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I. tests/test_coaldiff_float.c -lm */
#define CD_REAL float
#include <float.h>
#include <stdlib.h>
#include <string.h>

#include "coaldiff.h"
#include "dem.h"
#include "check.h"
#include "cd_test_util.h"

/* The paper's sheet (see test_coaldiff.c): fixed top row c_top, fixed bottom
   row c_bottom, free interior c0, measure = cell area, g_all = dp. */
typedef struct sheet {
    dem_hex h;
    int np, nl;
    double *x, *y, area, c_top, c_bottom, c0;
    int *row, *li, *lj;
    float *c, *m;
    void *work;
    unsigned char *role;
    cd_system s;
} sheet;

static void sheet_init(sheet *sh, int periodic, double dp) {
    int i;
    memset(sh, 0, sizeof *sh);
    sh->h.rows = 68; sh->h.cols = 30; sh->h.radius = 1.0; sh->h.periodic_x = periodic;
    sh->c_top = 0.5; sh->c_bottom = 0.2; sh->c0 = 0.6;
    if (dem_hex_counts(&sh->h, &sh->np, &sh->nl)) exit(2);
    sh->x = malloc(sizeof(double) * sh->np);
    sh->y = malloc(sizeof(double) * sh->np);
    sh->row = malloc(sizeof(int) * sh->np);
    sh->li = malloc(sizeof(int) * sh->nl);
    sh->lj = malloc(sizeof(int) * sh->nl);
    sh->c = malloc(sizeof(float) * sh->np);
    sh->m = malloc(sizeof(float) * sh->np);
    sh->role = malloc((size_t)sh->np);
    if (dem_hex_build(&sh->h, sh->x, sh->y, sh->row, sh->np, sh->li, sh->lj, sh->nl)) exit(2);
    sh->area = dem_hex_cell_area(1.0);
    for (i = 0; i < sh->np; ++i) {
        int k = sh->row[i];
        sh->m[i] = (float)sh->area;
        sh->role[i] = k == 0 || k == 67 ? CD_FIXED : CD_FREE;
        sh->c[i] = (float)(k == 0 ? sh->c_bottom : k == 67 ? sh->c_top : sh->c0);
    }
    sh->s = cd_default_system();
    sh->s.p.n = sh->np; sh->s.p.c = sh->c; sh->s.p.measure = sh->m; sh->s.p.role = sh->role;
    sh->s.l.n = sh->nl; sh->s.l.i = sh->li; sh->s.l.j = sh->lj; sh->s.l.g_all = (float)dp;
    sh->s.work_bytes = cd_work_bytes(&sh->s, CD_CRANK_NICOLSON); /* the most of the four without released_each */
    if (cd_work_bytes(&sh->s, CD_RKL2) > sh->s.work_bytes) sh->s.work_bytes = cd_work_bytes(&sh->s, CD_RKL2);
    sh->s.work = sh->work = malloc(sh->s.work_bytes);
}

static void sheet_free(sheet *sh) {
    free(sh->x); free(sh->y); free(sh->row); free(sh->li); free(sh->lj);
    free(sh->c); free(sh->m); free(sh->work); free(sh->role);
}

/* M_inf from the set-up: the initial excess over the linear steady state. */
static double sheet_m_inf(const sheet *sh) {
    double y0 = 1.0, y1 = 1.0 + 67 * sqrt(3.0), sum = 0;
    int i;
    for (i = 0; i < sh->np; ++i)
        if (sh->role[i] != CD_FIXED)
            sum += sh->area * ((double)sh->c[i] -
                               (sh->c_bottom + (sh->c_top - sh->c_bottom) * (sh->y[i] - y0) / (y1 - y0)));
    return sum;
}

static void test_float_type(void) {
    CHECK(sizeof(cd_real) == sizeof(float), "cd_real is %d bytes", (int)sizeof(cd_real));
}

/* held + released - rounding = initial to float round-off over 1e4 steps at dt_max. */
static void test_float_conservation(void) {
    int per;
    for (per = 0; per <= 1; ++per) {
        sheet sh;
        double initial, err;
        float lo = 1, hi = 0;
        int k, st = CD_OK;
        sheet_init(&sh, per, 6.0);
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        initial = held_of(&sh.s);
        for (k = 0; k < 10000 && st == CD_OK; ++k) {
            int i;
            st = cd_step(&sh.s, CD_EULER, sh.s.dt_max);
            for (i = 0; i < sh.np; ++i) { /* maximum principle, to the float values */
                if (sh.c[i] < lo) lo = sh.c[i];
                if (sh.c[i] > hi) hi = sh.c[i];
            }
        }
        err = fabs(held_of(&sh.s) + sh.s.released - sh.s.rounding - initial) / initial;
        CHECK(st == CD_OK, "step status %s", cd_status_message(st));
        /* the budget closes to float round-off (the links' amounts are summed
           in float, so sum dn is not exactly 0) once rounding is counted ... */
        CHECK(err < FLT_EPSILON, "%s: |held + released - rounding - initial| / initial = %.3g",
              per ? "periodic" : "sealed", err);
        /* ... and what float rounding itself created stays small */
        CHECK(fabs(sh.s.rounding) / initial < 1e-4, "%s: rounding gain %.3g of the initial amount",
              per ? "periodic" : "sealed", sh.s.rounding / initial);
        CHECK(sh.s.released > 0.5 * sheet_m_inf(&sh), "the run released %g", sh.s.released);
        CHECK(lo >= 0.2f && hi <= 0.6f, "float concentrations in [%.9g, %.9g]", lo, hi);
        sheet_free(&sh);
    }
}

/* The stored limit must not exceed the exact one: dt_max holds a cd_real value, the
   limit m / sum g is computed in double, and a step at dt_max must stay a
   convex combination (the header refuses steps above cd_stable_dt()). */
static void test_float_dt_max(void) {
    const double dps[] = {2, 6, 10, 50, 100};
    int k;
    for (k = 0; k < 5; ++k) {
        sheet sh;
        double exact;
        sheet_init(&sh, 1, dps[k]);
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        exact = (double)sh.m[0] / (6 * (double)sh.s.l.g_all); /* interior: 6 links */
        CHECK_REL(stable_dt(&sh.s), exact, 1e-15, "cd_stable_dt = m / (6 g)");
        CHECK((double)sh.s.dt_max <= exact,
              "D_p %g: stored dt_max %.10g exceeds the limit %.10g by %.2g relative (the cast to"
              " float rounded up; a step at dt_max is then not a convex combination)", dps[k],
              (double)sh.s.dt_max, exact, (double)sh.s.dt_max / exact - 1);
        CHECK((double)sh.s.dt_max > exact * (1 - 2 * FLT_EPSILON), "D_p %g: dt_max far below the limit",
              dps[k]);
        sheet_free(&sh);
    }
}

/* The budget in a frozen float state: once a step leaves every c bit-for-bit
   as it was, held is constant, yet the boundary rows keep exchanging the
   residual fluxes of the float-rounded profile. Those sub-ulp updates are
   booked both as released and as rounding, so the budget still closes. */
static void test_float_frozen_state(void) {
    sheet sh;
    float *prev;
    double held0, released0, rounding0, initial;
    int k, frozen = 0;
    sheet_init(&sh, 1, 6.0);
    prev = malloc(sizeof(float) * sh.np);
    CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
    initial = held_of(&sh.s);
    for (k = 0; k < 100000 && !frozen; ++k) {
        memcpy(prev, sh.c, sizeof(float) * sh.np);
        cd_step(&sh.s, CD_EULER, sh.s.dt_max);
        frozen = memcmp(prev, sh.c, sizeof(float) * sh.np) == 0;
    }
    CHECK(frozen, "the float state never froze in %d steps", k);
    held0 = held_of(&sh.s);
    released0 = sh.s.released;
    rounding0 = sh.s.rounding;
    for (k = 0; k < 1000; ++k) cd_step(&sh.s, CD_EULER, sh.s.dt_max);
    CHECK(held_of(&sh.s) == held0, "held changed in the frozen state");
    /* the fixed rows' flux imbalance, which the free particles' float c cannot
       store, is still booked as released; it must show in rounding, equally */
    CHECK(fabs((sh.s.released - released0) - (sh.s.rounding - rounding0)) < 1e-12 * initial,
          "frozen float state: released moved by %.3g but rounding by %.3g",
          sh.s.released - released0, sh.s.rounding - rounding0);
    free(prev);
    sheet_free(&sh);
}

/* The converged calibration: periodic sides, half time of M_t/M_inf, l = rows
   sqrt(3) r, D_m = tau_1/2 l^2 / t_1/2 within 0.5% of sqrt(3) D_p. */
static void test_float_calibration(void) {
    const double dps[] = {2, 6, 10, 50, 100};
    int k;
    for (k = 0; k < 5; ++k) {
        sheet sh;
        double m_inf, prev = 0, now = 0, dt, th, l = 68 * sqrt(3.0), ratio;
        int n = 0;
        sheet_init(&sh, 1, dps[k]);
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        m_inf = sheet_m_inf(&sh);
        dt = sh.s.dt_max;
        while (now < 0.5 && n < 100000) {
            prev = now;
            if (cd_step(&sh.s, CD_EULER, (float)dt) != CD_OK) break;
            now = sh.s.released / m_inf;
            ++n;
        }
        th = dt * ((n - 1) + (0.5 - prev) / (now - prev));
        ratio = cd_sheet_half_tau() * l * l / th / dps[k];
        CHECK(fabs(ratio / sqrt(3.0) - 1) < 0.005, "float, D_p %g: D_m/D_p = %.6f, not within 0.5%% of sqrt(3)",
              dps[k], ratio);
        sheet_free(&sh);
    }
}

/* RKL2 and the implicit steps count float rounding too: held + released -
   rounding = initial to double round-off, at 10 dt_max for 300 steps. */
static void test_float_budget_other_methods(void) {
    static const cd_method ms[3] = {CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
    static const char *const names[3] = {"rkl2", "backward-euler", "crank-nicolson"};
    int m;
    for (m = 0; m < 3; ++m) {
        sheet sh;
        double initial, err;
        int k, st = CD_OK;
        sheet_init(&sh, 1, 6.0);
        sh.s.cg_tol = 1e-6; /* what float CG can reach */
        CHECK(cd_prepare(&sh.s) == CD_OK, "prepare");
        initial = held_of(&sh.s);
        for (k = 0; k < 300 && st == CD_OK; ++k) st = cd_step(&sh.s, ms[m], 10 * sh.s.dt_max);
        err = fabs(held_of(&sh.s) + sh.s.released - sh.s.rounding - initial) / initial;
        CHECK(st == CD_OK, "%s: %s", names[m], cd_status_message(st));
        CHECK(err < 1e-13, "%s: |held + released - rounding - initial| / initial = %.3g", names[m], err);
        CHECK(fabs(sh.s.rounding) / initial < 1e-4, "%s: rounding %.3g", names[m], sh.s.rounding / initial);
        printf("  float %s: budget with rounding %.1e, rounding itself %.1e of the initial amount\n", names[m], err,
               sh.s.rounding / initial);
        sheet_free(&sh);
    }
}

/* The ends of the float range: a denormal measure (whose reciprocal
   overflows) is refused with its own status, and promptly; a limit above
   FLT_MAX is stored as FLT_MAX, a step at it stays finite; a dt that float
   cannot hold is refused. */
static void test_float_range(void) {
    float c[2] = {1, 0}, m[2] = {2.8e-45f, 1}, g[1] = {3}; /* limit 9.3e-46: float rounds it up */
    unsigned char role[2] = {CD_FREE, CD_FREE};
    int li[1] = {0}, lj[1] = {1}, st;
    double work[64], dt = 0;
    long where = -9;
    cd_system s = cd_default_system();
    s.p.n = 2; s.p.c = c; s.p.measure = m; s.p.role = role;
    s.l.n = 1; s.l.i = li; s.l.j = lj; s.l.g = g;
    s.work = work; s.work_bytes = sizeof work;
    st = cd_prepare(&s);
    CHECK(st == CD_ERR_TINY_MEASURE && s.dt_max == 0, "measure 2.8e-45: %s", cd_status_message(st));
    CHECK(cd_check(&s, &where) == CD_ERR_TINY_MEASURE && where == 0, "cd_check: at %ld", where);
    /* m = 3e38, g = 1e-37: the limit 3e75 is beyond float */
    m[0] = m[1] = 3e38f; g[0] = 1e-37f;
    st = cd_prepare(&s);
    CHECK(st == CD_OK && s.dt_max == (double)FLT_MAX, "limit 3e75: %s, dt_max %g", cd_status_message(st), s.dt_max);
    CHECK(cd_stable_dt(&s, &dt) == CD_OK && fabs(dt / 3e75 - 1) < 1e-6, "cd_stable_dt: %g", dt);
    st = cd_step(&s, CD_EULER, s.dt_max);
    CHECK(st == CD_OK && isfinite(c[0]) && isfinite(c[1]) && isfinite(s.released), "a step at FLT_MAX: %s, c %g %g",
          cd_status_message(st), (double)c[0], (double)c[1]);
    CHECK(fabs((double)c[0] + (double)c[1] - 1) < 1e-6, "and it conserves the amount: %g", (double)(c[0] + c[1]));
    /* nothing exchanges: any dt is stable, but float holds none above FLT_MAX */
    s.l.n = 0;
    CHECK(cd_prepare(&s) == CD_OK && s.dt_max == HUGE_VAL, "no links: dt_max inf");
    CHECK(cd_step(&s, CD_EULER, 1e300) == CD_ERR_INVALID_ARGUMENT, "dt = 1e300 in float");
    CHECK(cd_step(&s, CD_EULER, (double)FLT_MAX) == CD_OK, "dt = FLT_MAX in float");
}

int main(void) {
    RUN(test_float_range);
    RUN(test_float_type);
    RUN(test_float_conservation);
    RUN(test_float_dt_max);
    RUN(test_float_frozen_state);
    RUN(test_float_calibration);
    RUN(test_float_budget_other_methods);
    return check_summary();
}
