/* test_extremes.c - coaldiff.h at the extremes: each case either gives a
   result within a stated error or returns its status; never a silent NaN.
   Prints one line per case ("extreme: CASE -> OUTCOME"), the table that
   README.md quotes. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coaldiff.h"
#include "dem.h"
#include "cd_test_util.h"

static const cd_method METHODS[4] = {CD_EULER, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
static const char *const METHOD_NAMES[4] = {"euler", "rkl2", "backward-euler", "crank-nicolson"};

/* A 10 x 6 sealed sheet, top row fixed at c_top, the rest at c_in. */
typedef struct sheet {
    int np, nl, *row, *li, *lj;
    double *x, *y, *c;
    void *work;
    unsigned char *role;
    cd_system s;
} sheet;

static void sheet_init(sheet *sh, double g, double measure, double c_top, double c_in) {
    dem_hex h = dem_default_hex();
    int i;
    memset(sh, 0, sizeof *sh);
    h.rows = 10; h.cols = 6; h.radius = 1; h.periodic_x = 0;
    dem_hex_counts(&h, &sh->np, &sh->nl);
    sh->x = malloc(sizeof(double) * sh->np); sh->y = malloc(sizeof(double) * sh->np);
    sh->c = malloc(sizeof(double) * sh->np); sh->row = malloc(sizeof(int) * sh->np);
    sh->role = malloc(sh->np); sh->li = malloc(sizeof(int) * sh->nl); sh->lj = malloc(sizeof(int) * sh->nl);
    dem_hex_build(&h, sh->x, sh->y, sh->row, sh->np, sh->li, sh->lj, sh->nl);
    for (i = 0; i < sh->np; ++i) {
        sh->role[i] = sh->row[i] == h.rows - 1 ? CD_FIXED : CD_FREE;
        sh->c[i] = sh->row[i] == h.rows - 1 ? c_top : c_in;
    }
    sh->s = cd_default_system();
    sh->s.p.n = sh->np; sh->s.p.c = sh->c; sh->s.p.measure_all = measure; sh->s.p.role = sh->role;
    sh->s.l.n = sh->nl; sh->s.l.i = sh->li; sh->s.l.j = sh->lj; sh->s.l.g_all = g;
    sh->s.work_bytes = cd_work_bytes(&sh->s, CD_CRANK_NICOLSON); /* the most of the four without released_each */
    if (cd_work_bytes(&sh->s, CD_RKL2) > sh->s.work_bytes) sh->s.work_bytes = cd_work_bytes(&sh->s, CD_RKL2);
    sh->s.work = sh->work = malloc(sh->s.work_bytes);
}

static void sheet_free(sheet *sh) {
    free(sh->x); free(sh->y); free(sh->c); free(sh->row); free(sh->role); free(sh->li); free(sh->lj);
    free(sh->work);
}

/* Runs 50 steps of dt_mult x dt_max; checks finiteness, bounds and budget. */
static void run_case(const char *name, double g, double measure, double c_top, double c_in, int m, double dt_mult) {
    sheet sh;
    double lo = c_top < c_in ? c_top : c_in, hi = c_top < c_in ? c_in : c_top, initial, budget = 0;
    int i, k, st, finite = 1, bounded = 1;
    sheet_init(&sh, g, measure, c_top, c_in);
    st = cd_prepare(&sh.s);
    initial = held_of(&sh.s);
    for (k = 0; k < 50 && st == CD_OK; ++k) st = cd_step(&sh.s, METHODS[m], dt_mult * sh.s.dt_max);
    for (i = 0; i < sh.np; ++i) {
        finite &= isfinite(sh.c[i]) != 0;
        /* RKL2 is not positivity-proof: allow it a small overshoot */
        bounded &= sh.c[i] >= lo - (m == 1 ? 1e-3 : 1e-12) * (hi - lo) && sh.c[i] <= hi + (m == 1 ? 1e-3 : 1e-12) * (hi - lo);
    }
    {   /* relative to what is held or what moved, whichever is larger */
        double scale = initial > fabs(sh.s.released) ? initial : fabs(sh.s.released);
        if (scale > 0) budget = fabs(held_of(&sh.s) + sh.s.released - initial) / scale;
    }
    CHECK(st == CD_OK, "%s, %s: %s", name, METHOD_NAMES[m], cd_status_message(st));
    CHECK(finite, "%s, %s: a non-finite concentration", name, METHOD_NAMES[m]);
    CHECK(bounded, "%s, %s: left the initial range", name, METHOD_NAMES[m]);
    CHECK(budget < (m >= 2 ? 1e-9 : 1e-12), "%s, %s: budget off by %.3g", name, METHOD_NAMES[m], budget);
    printf("extreme: %-34s %-15s dt = %g dt_max -> %s, finite, within the initial range, budget %.1e\n", name,
           METHOD_NAMES[m], dt_mult, st == CD_OK ? "ok" : cd_status_message(st), budget);
    sheet_free(&sh);
}

/* D_p from 1e-9 to 1e9, each method at its natural step. */
static void test_conductance_range(void) {
    int e, m;
    for (e = -9; e <= 9; e += 3) {
        char name[64];
        snprintf(name, sizeof name, "D_p = 1e%d", e);
        for (m = 0; m < 4; ++m) run_case(name, pow(10.0, e), 2 * sqrt(3.0), 0.5, 0.6, m, m == 0 ? 1.0 : 10.0);
    }
}

/* Concentrations from 0 to 1e300, and tiny and huge cell measures. */
static void test_value_range(void) {
    int m;
    for (m = 0; m < 4; ++m) {
        run_case("c from 0 to 1e300", 6, 2 * sqrt(3.0), 0.0, 1e300, m, m == 0 ? 1.0 : 10.0);
        run_case("c from 1e300 to 0", 6, 2 * sqrt(3.0), 1e300, 0.0, m, m == 0 ? 1.0 : 10.0);
        run_case("c from 0 to 1e-300", 6, 2 * sqrt(3.0), 0.0, 1e-300, m, m == 0 ? 1.0 : 10.0);
        run_case("measure 1e-200", 6, 1e-200, 0.5, 0.6, m, m == 0 ? 1.0 : 10.0);
        run_case("measure 1e200", 6, 1e200, 0.5, 0.6, m, m == 0 ? 1.0 : 10.0);
    }
}

/* Time steps from far below to just above the explicit limit. */
static void test_time_steps(void) {
    static const double mult[5] = {1e-12, 1e-3, 0.5, 0.999999, 1.0};
    sheet sh;
    double *copy;
    int k, st;
    for (k = 0; k < 5; ++k) {
        char name[64];
        snprintf(name, sizeof name, "dt = %g dt_max", mult[k]);
        run_case(name, 6, 2 * sqrt(3.0), 0.5, 0.6, 0, mult[k]);
    }
    sheet_init(&sh, 6, 2 * sqrt(3.0), 0.5, 0.6);
    cd_prepare(&sh.s);
    copy = malloc(sizeof(double) * sh.np);
    memcpy(copy, sh.c, sizeof(double) * sh.np);
    st = cd_step(&sh.s, CD_EULER, nextafter(sh.s.dt_max, HUGE_VAL));
    CHECK(st == CD_ERR_UNSTABLE && memcmp(copy, sh.c, sizeof(double) * sh.np) == 0,
          "one ulp above dt_max: %s", cd_status_message(st));
    printf("extreme: %-34s %-15s -> %s, c untouched\n", "dt = dt_max + 1 ulp", "euler", cd_status_message(st));
    st = cd_step(&sh.s, CD_EULER, HUGE_VAL);
    CHECK(st == CD_ERR_INVALID_ARGUMENT, "dt = inf: %s", cd_status_message(st));
    printf("extreme: %-34s %-15s -> %s\n", "dt = inf", "any", cd_status_message(st));
    st = cd_step(&sh.s, CD_EULER, NAN);
    CHECK(st == CD_ERR_INVALID_ARGUMENT, "dt = NaN: %s", cd_status_message(st));
    printf("extreme: %-34s %-15s -> %s\n", "dt = NaN", "any", cd_status_message(st));
    st = cd_step(&sh.s, CD_RKL2, 1e13 * sh.s.dt_max);
    CHECK(st == CD_ERR_TOO_MUCH_WORK && memcmp(copy, sh.c, sizeof(double) * sh.np) == 0, "RKL2 at 1e13 dt_max: %s",
          cd_status_message(st));
    printf("extreme: %-34s %-15s -> %s (6e6 stages, above max_substeps), c untouched\n", "dt = 1e13 dt_max", "rkl2",
           cd_status_message(st));
    st = cd_advance(&sh.s, CD_EULER, 1e20 * sh.s.dt_max);
    CHECK(st == CD_ERR_TOO_MUCH_WORK && memcmp(copy, sh.c, sizeof(double) * sh.np) == 0,
          "cd_advance of 1e20 dt_max: %s", cd_status_message(st));
    printf("extreme: %-34s %-15s -> %s (1e20 sub-steps refused), c untouched\n", "cd_advance 1e20 dt_max", "euler",
           cd_status_message(st));
    free(copy);
    sheet_free(&sh);
}

/* Zero, one and two particles; no links. */
static void test_tiny_systems(void) {
    double c[2], m[2] = {1, 3}, work[128], k_env = 2, c_env = 0.5;
    unsigned char role[2] = {CD_FREE, CD_FREE};
    int li = 0, lj = 1, n, st, mm;
    cd_system s = cd_default_system();
    st = cd_prepare(&s);
    CHECK(st == CD_OK && cd_step(&s, CD_EULER, 1.0) == CD_OK, "zero particles: %s", cd_status_message(st));
    s.work = work; s.work_bytes = sizeof work;
    printf("extreme: %-34s %-15s -> ok, nothing to do\n", "no particles, no links", "any");

    c[0] = 0.7;
    s.p.n = 1; s.p.c = c; s.p.measure = m;
    st = cd_prepare(&s);
    CHECK(st == CD_OK && s.dt_max == HUGE_VAL, "one free particle: dt_max = %g", s.dt_max);
    CHECK(cd_step(&s, CD_EULER, 1e6) == CD_OK && c[0] == 0.7, "one free particle does not change");
    printf("extreme: %-34s %-15s -> ok, dt_max = inf, c unchanged\n", "one particle, no links", "euler");

    role[0] = CD_EXPOSED; s.p.role = role; s.p.k_env = &k_env; s.p.c_env = &c_env;
    for (mm = 0; mm < 4; ++mm) {
        double exact;
        c[0] = 0.7; s.released = 0;
        st = cd_prepare(&s);
        for (n = 0; n < 10 && st == CD_OK; ++n) st = cd_step(&s, METHODS[mm], s.dt_max);
        /* explicit Euler at dt = m/k lands on c_env in one step exactly */
        exact = mm == 0 ? c_env : c_env + 0.2 * exp(-10.0);
        CHECK(st == CD_OK && fabs(c[0] - exact) <= (mm == 0 ? 0 : 0.03), "one exposed particle, %s: c = %.17g",
              METHOD_NAMES[mm], c[0]);
        CHECK(fabs(m[0] * c[0] + s.released - m[0] * 0.7) < 1e-15, "one exposed particle, %s: budget", METHOD_NAMES[mm]);
        printf("extreme: %-34s %-15s -> ok, c = %.6f (exact %.6f)\n", "one exposed particle, 10 dt_max", METHOD_NAMES[mm],
               c[0], mm == 0 ? c_env : c_env + 0.2 * exp(-10.0));
    }

    /* two particles, one link: the difference decays by (1 - g dt (1/m0 + 1/m1)) per step */
    role[0] = CD_FREE;
    s.p.n = 2; s.l.n = 1; s.l.i = &li; s.l.j = &lj; s.l.g_all = 1.5;
    c[0] = 1; c[1] = 0;
    st = cd_prepare(&s);
    for (n = 0; n < 7; ++n) cd_step(&s, CD_EULER, 0.5 * s.dt_max);
    {
        double f = 1 - 1.5 * 0.5 * s.dt_max * (1 / m[0] + 1 / m[1]);
        CHECK(fabs((c[0] - c[1]) - pow(f, 7)) < 1e-15 && fabs(m[0] * c[0] + m[1] * c[1] - 1) < 1e-15,
              "two particles: difference %.17g, expected %.17g", c[0] - c[1], pow(f, 7));
        printf("extreme: %-34s %-15s -> ok, c0 - c1 = %.15f (exact %.15f)\n", "two particles, one link", "euler",
               c[0] - c[1], pow(f, 7));
    }
}

int main(void) {
    RUN(test_conductance_range);
    RUN(test_value_range);
    RUN(test_time_steps);
    RUN(test_tiny_systems);
    return check_summary();
}
