/* test_coaldiff_faults.c - coaldiff.h against hostile input: every fault gives
   its own status with the caller's arrays, the budgets and dt_max exactly as
   they were (compared bit for bit with a copy taken before the call), and no
   call crashes, hangs, indexes out of bounds or turns a value non-finite in
   silence. The references are exact: copies of the state, the linear steady
   state, limits and stage counts worked out here, the documented values of
   Crank's functions at the ends of their ranges. */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coaldiff.h"
#include "dem.h"
#include "cd_test_util.h"

static const cd_method METHODS[4] = {CD_EULER, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
static const char *const NAMES[4] = {"euler", "rkl2", "backward-euler", "crank-nicolson"};

/* ---- a small system and a copy of everything a call may change --------------- */

#define TN 8
typedef struct tiny {
    double c[TN], m[TN], g[2 * TN], k_env[TN], c_env[TN], each[TN];
    unsigned char role[TN];
    int li[2 * TN], lj[2 * TN];
    double work[2048]; /* 16 KiB: more than cd_work_bytes of any method here */
    cd_system s;
} tiny;

/* A chain 0 - 1 - ... - n-1, unit measures and conductances, all free, with
   environment arrays (zero) and released_each attached. */
static void tiny_chain(tiny *t, int n) {
    int i;
    memset(t, 0, sizeof *t);
    t->s = cd_default_system();
    for (i = 0; i < n; ++i) { t->c[i] = 0.1 * (i + 1); t->m[i] = 1; t->role[i] = CD_FREE; }
    for (i = 0; i + 1 < n; ++i) { t->li[i] = i; t->lj[i] = i + 1; t->g[i] = 1; }
    t->s.p.n = n; t->s.p.c = t->c; t->s.p.measure = t->m; t->s.p.role = t->role;
    t->s.p.k_env = t->k_env; t->s.p.c_env = t->c_env; t->s.p.released_each = t->each;
    t->s.l.n = n - 1; t->s.l.i = t->li; t->s.l.j = t->lj; t->s.l.g = t->g;
    t->s.work = t->work; t->s.work_bytes = sizeof t->work;
}

typedef struct copy {
    double c[TN], each[TN], released, rounding, dt_max;
    int n;
} copy;

static void take(copy *k, const tiny *t) {
    k->n = t->s.p.n;
    memcpy(k->c, t->c, sizeof k->c);
    memcpy(k->each, t->each, sizeof k->each);
    k->released = t->s.released; k->rounding = t->s.rounding; k->dt_max = t->s.dt_max;
}

/* Bit for bit as taken (NaN compares equal to itself here). */
static int same(const copy *k, const tiny *t) {
    return memcmp(k->c, t->c, sizeof k->c) == 0 && memcmp(k->each, t->each, sizeof k->each) == 0 &&
           memcmp(&k->released, &t->s.released, sizeof(double)) == 0 &&
           memcmp(&k->rounding, &t->s.rounding, sizeof(double)) == 0 &&
           memcmp(&k->dt_max, &t->s.dt_max, sizeof(double)) == 0;
}

static int all_finite(const tiny *t) {
    int i, ok = isfinite(t->s.released) && isfinite(t->s.rounding);
    for (i = 0; i < t->s.p.n; ++i) ok &= isfinite(t->c[i]) && isfinite(t->each[i]);
    return ok;
}

/* The promise: an OK step leaves a finite state and budgets, any other status
   leaves everything as it was. */
static int kept_promise(const tiny *t, int st, const copy *before) {
    return st == CD_OK ? all_finite(t) : same(before, t);
}

/* ---- the NULL system ---------------------------------------------------------- */

static void test_null_system(void) {
    double dt = 1, buf[4];
    cd_stats stats;
    cd_exposure e = cd_default_exposure();
    long where;
    int m, link = 0;
    for (m = 0; m < 4; ++m) {
        CHECK(cd_step(NULL, METHODS[m], 1.0) == CD_ERR_INVALID_ARGUMENT, "cd_step(NULL, %s)", NAMES[m]);
        CHECK(cd_advance(NULL, METHODS[m], 1.0) == CD_ERR_INVALID_ARGUMENT, "cd_advance(NULL, %s)", NAMES[m]);
    }
    CHECK(cd_step_euler(NULL, 1) == CD_ERR_INVALID_ARGUMENT && cd_step_rkl2(NULL, 1) == CD_ERR_INVALID_ARGUMENT &&
              cd_step_backward_euler(NULL, 1) == CD_ERR_INVALID_ARGUMENT &&
              cd_step_crank_nicolson(NULL, 1) == CD_ERR_INVALID_ARGUMENT,
          "the four steps of a NULL system");
    CHECK(cd_prepare(NULL) == CD_ERR_INVALID_ARGUMENT && cd_check(NULL, &where) == CD_ERR_INVALID_ARGUMENT &&
              cd_stable_dt(NULL, &dt) == CD_ERR_INVALID_ARGUMENT && cd_get_stats(NULL, &stats) == CD_ERR_INVALID_ARGUMENT,
          "prepare, check, stable_dt, get_stats of a NULL system");
    CHECK(cd_work_bytes(NULL, CD_EULER) == 0, "cd_work_bytes(NULL) is 0");
    CHECK(cd_surface_from_coordination(NULL, 6, 1.0, buf) == CD_ERR_INVALID_ARGUMENT &&
              cd_expose_surface(NULL, &e) == CD_ERR_INVALID_ARGUMENT &&
              cd_open_links(NULL, &e, &link, 1, NULL) == CD_ERR_INVALID_ARGUMENT,
          "the exposure calls of a NULL system");
}

/* ---- finite inputs whose step would not be finite ------------------------------------ */

/* c = +-1e308 along a chain: the link differences overflow. */
static void test_overflow_concentrations(void) {
    int m;
    for (m = 0; m < 4; ++m) {
        tiny t;
        copy k;
        int i, st;
        tiny_chain(&t, 4);
        for (i = 0; i < 4; ++i) t.c[i] = i % 2 ? -1e308 : 1e308;
        CHECK(cd_check(&t.s, NULL) == CD_OK && cd_prepare(&t.s) == CD_OK, "%s: valid input", NAMES[m]);
        take(&k, &t);
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(kept_promise(&t, st, &k), "%s, c = +-1e308: status %s, state not as promised", NAMES[m],
              cd_status_message(st));
        if (METHODS[m] == CD_EULER)
            CHECK(st == CD_ERR_NON_FINITE, "euler, c = +-1e308: %s", cd_status_message(st));
    }
}

/* One exposed particle with m = k_env = c_env = 1e300: the amounts overflow. */
static void test_overflow_exposed(void) {
    int m;
    for (m = 0; m < 4; ++m) {
        tiny t;
        copy k;
        int st;
        tiny_chain(&t, 1);
        t.m[0] = 1e300; t.k_env[0] = 1e300; t.c_env[0] = 1e300; t.c[0] = 0; t.role[0] = CD_EXPOSED;
        CHECK(cd_check(&t.s, NULL) == CD_OK && cd_prepare(&t.s) == CD_OK, "%s: valid input", NAMES[m]);
        take(&k, &t);
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "%s, m = k_env = c_env = 1e300: %s (released %g)",
              NAMES[m], cd_status_message(st), t.s.released);
    }
}

/* Crank-Nicolson next to a reservoir at 1e308 with dt = 1e6: the solution
   (about 2e308) overflows only when it is put back in real units. */
static void test_overflow_unscale(void) {
    tiny t;
    copy k;
    int st;
    tiny_chain(&t, 2);
    t.c[0] = 0; t.c[1] = 1e308; t.role[1] = CD_FIXED;
    CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
    take(&k, &t);
    st = cd_step(&t.s, CD_CRANK_NICOLSON, 1e6);
    CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "crank-nicolson by 1e308, dt 1e6: %s, c0 = %g",
          cd_status_message(st), t.c[0]);
}

static const char *const NAN_PLACE[4] = {"c", "c_env", "a fixed c", "nowhere"};

/* A chain of 5, particle 0 fixed, particle 4 exposed without links, prepared; then a NaN
   in a linked free particle's c (where 0), the exposed one's c_env (1), the fixed one's
   c (2), or nowhere (3). */
static void nan_chain(tiny *t, int where) {
    tiny_chain(t, 5);
    t->role[4] = CD_EXPOSED; t->k_env[4] = 0.5; t->c_env[4] = 0.2;
    t->role[0] = CD_FIXED;
    t->s.l.n = 3;
    CHECK(cd_prepare(&t->s) == CD_OK, "prepare");
    if (where == 0) t->c[2] = NAN;
    else if (where == 1) t->c_env[4] = NAN;
    else if (where == 2) t->c[0] = NAN;
}

/* NaN put into c or c_env after cd_prepare: every method refuses. */
static void test_nan_after_prepare(void) {
    int m, where;
    for (m = 0; m < 4; ++m)
        for (where = 0; where < 3; ++where) {
            tiny t;
            copy k;
            int st;
            nan_chain(&t, where);
            take(&k, &t);
            st = cd_step(&t.s, METHODS[m], 0.5 * t.s.dt_max);
            CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "%s, NaN in %s: %s", NAMES[m], NAN_PLACE[where],
                  cd_status_message(st));
        }
}

/* The same NaNs with a step of length 0, and cd_advance when nothing exchanges
   (dt_max = HUGE_VAL: no sub-step): every method and both calls refuse them; a finite
   state's step of 0 is CD_OK with everything as it was. */
static void test_zero_step(void) {
    int m, where, adv;
    for (m = 0; m < 4; ++m)
        for (adv = 0; adv < 2; ++adv)
            for (where = 0; where < 4; ++where) {
                tiny t;
                copy k;
                int st;
                nan_chain(&t, where);
                take(&k, &t);
                st = adv ? cd_advance(&t.s, METHODS[m], 0) : cd_step(&t.s, METHODS[m], 0);
                if (where < 3)
                    CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "%s(%s, 0), NaN in %s: %s",
                          adv ? "cd_advance" : "cd_step", NAMES[m], NAN_PLACE[where], cd_status_message(st));
                else
                    CHECK(st == CD_OK && same(&k, &t), "%s(%s, 0) of a finite state: %s, nothing changed",
                          adv ? "cd_advance" : "cd_step", NAMES[m], cd_status_message(st));
            }
    /* nothing exchanges: two free particles, no link */
    for (m = 0; m < 4; ++m) {
        tiny t;
        copy k;
        int st;
        tiny_chain(&t, 2);
        t.s.l.n = 0;
        CHECK(cd_prepare(&t.s) == CD_OK && t.s.dt_max == HUGE_VAL, "prepare, no link: dt_max = inf");
        t.c[0] = NAN;
        take(&k, &t);
        st = cd_advance(&t.s, METHODS[m], 0.5);
        CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "no link, cd_advance(%s, 0.5) on c = NaN: %s", NAMES[m],
              cd_status_message(st));
        st = cd_step(&t.s, METHODS[m], 0);
        CHECK(st == CD_ERR_NON_FINITE && same(&k, &t), "no link, cd_step(%s, 0) on c = NaN: %s", NAMES[m],
              cd_status_message(st));
        t.c[0] = 0.25;
        st = cd_advance(&t.s, METHODS[m], 0.5);
        CHECK(st == CD_OK && fabs(t.c[0] - 0.25) < 1e-16 && fabs(t.c[1] - 0.2) < 1e-16,
              "no link, cd_advance(%s, 0.5): %s, c as it was (to RKL2's stage rounding)", NAMES[m],
              cd_status_message(st));
    }
}

/* ---- the implicit budget at any dt ---------------------------------------------------- */

static const double C_TOP = HEX_SHEET_TOP, C_BOTTOM = HEX_SHEET_BOTTOM;


/* Backward Euler and Crank-Nicolson, 3 steps each of dt = 1, 1e10, ..., 1e100:
   held + released = initial to round-off (the fluxes in and out of the sheet
   near its steady state are O(1) each; dt times their difference is not the
   amount released). Backward Euler at dt >= 1e10 also lands on the linear
   steady state. */
static void test_implicit_budget_any_dt(void) {
    int m, e;
    for (m = 2; m < 4; ++m) {
        double worst = 0, worst_dt = 0, worst_steady = 0;
        int ok = 1;
        for (e = 0; e <= 100; e += 10) {
            hex_sheet sh;
            double initial, err;
            int k, i, st = CD_OK;
            hex_sheet_init(&sh, 16, 3, 6);
            initial = held_of(&sh.s);
            for (k = 0; k < 3 && st == CD_OK; ++k) st = cd_step(&sh.s, METHODS[m], pow(10.0, e));
            ok &= st == CD_OK;
            err = fabs(held_of(&sh.s) + sh.s.released - initial) / initial;
            if (err > worst) { worst = err; worst_dt = pow(10.0, e); }
            if (METHODS[m] == CD_BACKWARD_EULER && e >= 10)
                for (i = 0; i < sh.np; ++i) {
                    double d = fabs(sh.c[i] - (C_BOTTOM + (C_TOP - C_BOTTOM) * sh.row[i] / 15.0));
                    if (d > worst_steady) worst_steady = d;
                }
            hex_sheet_free(&sh);
        }
        CHECK(ok, "%s: a step failed", NAMES[m]);
        CHECK(worst <= 1e-14, "%s: |held + released - initial| / initial = %.3g at dt = %g", NAMES[m], worst,
              worst_dt);
        if (METHODS[m] == CD_BACKWARD_EULER)
            CHECK(worst_steady < 1e-9, "backward-euler: off the steady state by %.3g", worst_steady);
        printf("  %s, dt = 1 .. 1e100: budget within %.1e of the initial amount\n", NAMES[m], worst);
    }
}

/* RKL2 at 1e5 stages (dt ~ 2.5e9 dt_max) keeps its budget too, and never
   moves a fixed particle. */
static void test_rkl2_long(void) {
    hex_sheet sh;
    double initial, s = 1e5, err;
    int i, st, moved = 0;
    hex_sheet_init(&sh, 16, 3, 6);
    initial = held_of(&sh.s);
    st = cd_step(&sh.s, CD_RKL2, (s * s + s - 2) / 4 * sh.s.dt_max * (1 - 1e-12));
    err = fabs(held_of(&sh.s) + sh.s.released - initial) / initial;
    for (i = 0; i < sh.np; ++i)
        if (sh.role[i] == CD_FIXED) moved += sh.c[i] != (sh.row[i] == 0 ? C_BOTTOM : C_TOP);
    CHECK(st == CD_OK && sh.s.last_iterations == 100000, "rkl2 at 1e5 stages: %s, %d stages",
          cd_status_message(st), sh.s.last_iterations);
    CHECK(err < 1e-11, "rkl2 at 1e5 stages: budget %.3g", err);
    CHECK(moved == 0, "rkl2 moved %d fixed particles", moved);
    hex_sheet_free(&sh);
}

/* ---- the work block ---------------------------------------------------------------- */

static void test_work_block(void) {
    tiny t;
    copy k;
    int m, st;
    for (m = 0; m < 4; ++m) {
        size_t need;
        tiny_chain(&t, 6);
        CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
        need = cd_work_bytes(&t.s, METHODS[m]);
        CHECK(need > 0 && need <= sizeof t.work, "%s: cd_work_bytes %lu", NAMES[m], (unsigned long)need);
        take(&k, &t);
        t.s.work_bytes = need - 1;
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(st == CD_ERR_WORK_SIZE && same(&k, &t), "%s, one byte short: %s", NAMES[m], cd_status_message(st));
        t.s.work = NULL; t.s.work_bytes = need;
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(st == CD_ERR_WORK_SIZE && same(&k, &t), "%s, no block: %s", NAMES[m], cd_status_message(st));
        t.s.work = (char *)t.work + 1;
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(st == CD_ERR_INVALID_ARGUMENT && same(&k, &t), "%s, misaligned: %s", NAMES[m], cd_status_message(st));
        t.s.work = t.work;
        st = cd_step(&t.s, METHODS[m], t.s.dt_max);
        CHECK(st == CD_OK, "%s, exactly cd_work_bytes: %s", NAMES[m], cd_status_message(st));
    }
    /* the calls without a method need what the smallest method says */
    tiny_chain(&t, 6);
    t.s.work_bytes = cd_work_bytes(&t.s, CD_EULER) - 1;
    CHECK(cd_check(&t.s, NULL) == CD_ERR_WORK_SIZE && cd_prepare(&t.s) == CD_ERR_WORK_SIZE,
          "check and prepare with a short block");
    /* RKL2 keeping released_each needs more than without it: a block sized
       without it is refused once released_each is set */
    tiny_chain(&t, 6);
    CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
    t.s.p.released_each = NULL;
    t.s.work_bytes = cd_work_bytes(&t.s, CD_RKL2);
    t.s.p.released_each = t.each;
    CHECK(cd_work_bytes(&t.s, CD_RKL2) > t.s.work_bytes, "released_each grows RKL2's block");
    take(&k, &t);
    st = cd_step(&t.s, CD_RKL2, 5 * t.s.dt_max);
    CHECK(st == CD_ERR_WORK_SIZE && same(&k, &t), "rkl2 with released_each, block without: %s", cd_status_message(st));
    /* a block of n reals, as a host might guess it, for RKL2: refused, and nothing past it written */
    {
        double *guess = malloc(sizeof(double) * (6 + 64));
        int i, intact = 1;
        for (i = 0; i < 6 + 64; ++i) guess[i] = -7;
        tiny_chain(&t, 6);
        t.s.p.released_each = NULL;
        CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
        t.s.work = guess; t.s.work_bytes = sizeof(double) * 6;
        st = cd_step(&t.s, CD_RKL2, 5 * t.s.dt_max);
        for (i = 0; i < 6 + 64; ++i) intact &= guess[i] == -7;
        CHECK(st == CD_ERR_WORK_SIZE && intact, "rkl2 with n reals: %s", cd_status_message(st));
        free(guess);
    }
    /* sizes that do not fit size_t are 0, never wrapped */
    {
        cd_system big = cd_default_system();
        size_t b;
        big.p.n = INT_MAX; big.l.n = INT_MAX;
        b = cd_work_bytes(&big, CD_CRANK_NICOLSON);
        CHECK(b == 0 || b >= 6 * (size_t)INT_MAX * sizeof(cd_real), "huge counts: %lu bytes", (unsigned long)b);
    }
}

/* ---- the limits of one call's work ---------------------------------------------------- */

static void test_work_limits(void) {
    tiny t;
    copy k;
    double need;
    int st, s;
    /* cd_rkl2_stages outside its range: -1, no conversion of a huge double to int */
    CHECK(cd_rkl2_stages(1e30, 1) == -1 && cd_rkl2_stages(HUGE_VAL, 1) == -1 && cd_rkl2_stages(NAN, 1) == -1 &&
              cd_rkl2_stages(-1, 1) == -1 && cd_rkl2_stages(1, 0) == -1 && cd_rkl2_stages(1, NAN) == -1,
          "cd_rkl2_stages out of range");
    CHECK(cd_rkl2_stages(1, HUGE_VAL) == 2 && cd_rkl2_stages(0, 1) == 2, "two stages at least");
    need = 4.0 * 3e9; /* dt / dt_max = 3e9, above 2^31 */
    s = cd_rkl2_stages(3e9, 1);
    CHECK(s > 0 && (double)s * s + s - 2 >= need && (double)(s - 1) * (s - 1) + (s - 1) - 2 < need,
          "dt / dt_max = 3e9: %d stages", s);
    /* RKL2 above max_substeps */
    tiny_chain(&t, 4);
    CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
    take(&k, &t);
    st = cd_step(&t.s, CD_RKL2, 1e13 * t.s.dt_max);
    CHECK(st == CD_ERR_TOO_MUCH_WORK && same(&k, &t), "rkl2 at 1e13 dt_max: %s", cd_status_message(st));
    t.s.max_substeps = 5;
    st = cd_step(&t.s, CD_RKL2, 10 * t.s.dt_max); /* 6 stages: 36 + 6 - 2 >= 40 */
    CHECK(st == CD_ERR_TOO_MUCH_WORK && same(&k, &t), "rkl2, 6 stages over a limit of 5: %s", cd_status_message(st));
    st = cd_step(&t.s, CD_RKL2, 5 * t.s.dt_max); /* 5 stages: 25 + 5 - 2 >= 20 > 16 + 4 - 2 */
    CHECK(st == CD_OK && t.s.last_iterations == 5, "rkl2, 5 stages: %s, %d", cd_status_message(st),
          t.s.last_iterations);
    /* cd_advance with Euler: 1e9 sub-steps are refused at once */
    tiny_chain(&t, 4);
    CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
    take(&k, &t);
    st = cd_advance(&t.s, CD_EULER, 1e9 * t.s.dt_max);
    CHECK(st == CD_ERR_TOO_MUCH_WORK && same(&k, &t), "cd_advance of 1e9 dt_max: %s", cd_status_message(st));
    t.s.max_substeps = 10;
    st = cd_advance(&t.s, CD_EULER, 10.5 * t.s.dt_max);
    CHECK(st == CD_ERR_TOO_MUCH_WORK && same(&k, &t), "11 sub-steps over a limit of 10: %s", cd_status_message(st));
    st = cd_advance(&t.s, CD_EULER, 10 * t.s.dt_max);
    CHECK(st == CD_OK && t.s.last_iterations == 10, "10 sub-steps: %s, %d", cd_status_message(st),
          t.s.last_iterations);
    t.s.max_substeps = 0;
    CHECK(cd_advance(&t.s, CD_EULER, t.s.dt_max) == CD_ERR_BAD_SETTING, "max_substeps 0");
}

/* cg_tol must be finite and positive, cg_max_iter >= 0. */
static void test_settings(void) {
    const double bad_tol[4] = {HUGE_VAL, NAN, 0, -1e-12};
    int i, m;
    for (i = 0; i < 5; ++i)
        for (m = 2; m < 4; ++m) {
            tiny t;
            copy k;
            int st;
            tiny_chain(&t, 4);
            CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
            if (i < 4) t.s.cg_tol = bad_tol[i];
            else t.s.cg_max_iter = -1;
            take(&k, &t);
            st = cd_step(&t.s, METHODS[m], 10 * t.s.dt_max);
            CHECK(st == CD_ERR_BAD_SETTING && same(&k, &t), "%s, %s: %s", NAMES[m],
                  i < 4 ? "bad cg_tol" : "cg_max_iter -1", cd_status_message(st));
            CHECK(cd_check(&t.s, NULL) == CD_ERR_BAD_SETTING, "cd_check sees it");
            CHECK(cd_step(&t.s, CD_EULER, t.s.dt_max) == CD_OK, "euler does not use the CG settings");
        }
}

/* ---- what the hot steps index ------------------------------------------------------------ */

/* After cd_prepare a role or an environment array changes: the steps refuse
   with the state as it was. A link index changed in place is not seen where
   the steps use the link rows cd_prepare built (rows forced: the same step
   as before the change; the next cd_prepare refuses the index), and refused
   where they read the link list (the layout cd_prepare chooses for the
   chain's short runs). Link arrays replaced by others are: the rows no
   longer match, the steps read the link list and refuse. Either way no
   access out of bounds. */
static void test_changed_after_prepare(void) {
    int m, fault, rows;
    for (rows = 0; rows < 2; ++rows) {
        for (m = 0; m < 4; ++m)
            for (fault = 0; fault < 6; ++fault) {
                tiny t, u;
                copy k;
                int st, expect = CD_OK, lj2[2 * TN];
                tiny_chain(&t, 6);
                tiny_chain(&u, 6);
                CHECK(cd_prepare(&t.s) == CD_OK && cd_prepare(&u.s) == CD_OK, "prepare");
                CHECK(cd__rows_of(&t.s) && cd__rows_of(&t.s)->list == 1, "the chain's short runs: the link list");
                if (rows) ((cd__rows *)t.s.work)->list = ((cd__rows *)u.s.work)->list = 0;
                if (fault < 2 && !rows) expect = CD_ERR_INDEX_RANGE;
                if (fault == 0) t.lj[2] = 6;
                else if (fault == 1) t.li[0] = -1;
                else if (fault == 2) { t.role[3] = 9; expect = CD_ERR_BAD_ROLE; }
                else if (fault == 3) { t.role[3] = CD_EXPOSED; t.s.p.c_env = NULL; expect = CD_ERR_NO_ENVIRONMENT; }
                else {
                    memcpy(lj2, t.lj, sizeof lj2);
                    lj2[2] = fault == 4 ? 6 : -1;
                    t.s.l.j = lj2;
                    expect = CD_ERR_INDEX_RANGE;
                }
                take(&k, &t);
                st = cd_step(&t.s, METHODS[m], 0.5 * t.s.dt_max);
                if (expect != CD_OK) {
                    CHECK(st == expect && same(&k, &t), "%s, %s, fault %d: %s, expected %s", NAMES[m],
                          rows ? "rows" : "list", fault, cd_status_message(st), cd_status_message(expect));
                    continue;
                }
                CHECK(st == CD_OK && cd_step(&u.s, METHODS[m], 0.5 * u.s.dt_max) == CD_OK &&
                          memcmp(t.c, u.c, sizeof t.c) == 0 && memcmp(t.each, u.each, sizeof t.each) == 0 &&
                          t.s.released == u.s.released,
                      "%s, fault %d: %s, not the step of the links as prepared", NAMES[m], fault, cd_status_message(st));
                CHECK(cd_prepare(&t.s) == CD_ERR_INDEX_RANGE, "%s, fault %d: the next cd_prepare refuses it", NAMES[m],
                      fault);
            }
    }
}

/* The link rows in the work block changed between calls (a neighbour beyond
   the particles, a run longer than the system, an entry's conductances
   beyond the copy or before it): the steps refuse with the state as it was,
   never read out of bounds. */
static void test_rows_corrupted(void) {
    int m, fault;
    for (m = 0; m < 4; ++m)
        for (fault = 0; fault < 4; ++fault) {
            tiny t;
            copy k;
            const cd__rows *r;
            int st;
            tiny_chain(&t, 6);
            CHECK(cd_prepare(&t.s) == CD_OK, "prepare");
            ((cd__rows *)t.s.work)->list = 0; /* the rows, although their runs are short */
            r = (const cd__rows *)t.s.work;
            if (fault == 0) ((int *)(void *)((char *)t.s.work + r->off))[0] = 1000000;
            else if (fault == 1) ((cd__run *)(void *)((char *)t.s.work + r->runs))[0].len = 1000;
            else ((int *)(void *)((char *)t.s.work + r->gof))[0] = fault == 2 ? 2 * t.s.l.n : -1;
            take(&k, &t);
            st = cd_step(&t.s, METHODS[m], 0.5 * t.s.dt_max);
            CHECK(st == CD_ERR_INDEX_RANGE && same(&k, &t), "%s, rows fault %d: %s", NAMES[m], fault,
                  cd_status_message(st));
        }
}

/* ---- measures at the ends of the range --------------------------------------------------- */

static void test_tiny_measures(void) {
    tiny t;
    long where = -9;
    int st;
    /* a denormal measure: its reciprocal overflows */
    tiny_chain(&t, 3);
    t.m[1] = 5e-324;
    CHECK(cd_check(&t.s, &where) == CD_ERR_TINY_MEASURE && where == 1, "check: %s at %ld",
          cd_status_message(cd_check(&t.s, NULL)), where);
    t.s.dt_max = 0.25;
    st = cd_prepare(&t.s);
    CHECK(st == CD_ERR_TINY_MEASURE && t.s.dt_max == 0.25, "prepare: %s, dt_max %g", cd_status_message(st),
          t.s.dt_max);
    /* normal measures, conductances so large that the limit underflows */
    tiny_chain(&t, 3);
    t.m[0] = t.m[1] = t.m[2] = 1e-300; t.g[0] = t.g[1] = 1e300;
    CHECK(cd_check(&t.s, NULL) == CD_OK, "valid input");
    st = cd_prepare(&t.s);
    CHECK(st == CD_ERR_NO_STABLE_STEP && t.s.dt_max == 0, "limit below the smallest double: %s",
          cd_status_message(st));
}

/* ---- read-back ------------------------------------------------------------------------- */

static void test_stats_overflow(void) {
    tiny t;
    cd_stats out;
    int st;
    tiny_chain(&t, 1);
    t.m[0] = 1e300; t.c[0] = 1e300; /* each finite, the amount held is not */
    memset(&out, 0x5a, sizeof out);
    st = cd_get_stats(&t.s, &out);
    CHECK(st == CD_ERR_NON_FINITE, "held of 1e600: %s", cd_status_message(st));
    {
        cd_stats ref;
        memset(&ref, 0x5a, sizeof ref);
        CHECK(memcmp(&out, &ref, sizeof out) == 0, "a refused cd_get_stats wrote its output");
    }
    t.c[0] = 2;
    CHECK(cd_get_stats(&t.s, &out) == CD_OK && out.held == 2e300 && out.total == 2e300, "held of 2e300");
}

/* ---- Crank's and Bessel's functions at the ends of their ranges -------------------------- */

typedef double (*fn_tau)(double);
static double sl(double t) { return cd_sheet_loss(t, 1e-14); }
static double slt(double t) { return cd_sheet_loss_terms(t, 50); }
static double sls(double t) { return cd_sheet_loss_short(t, 20); }
static double sltail(double t) { return cd_sheet_loss_tail(t, 5); }
static double sp(double t) { return cd_sheet_profile(0.3, t, 0.6, 0.5, 0.2, 50); }
static double cl(double t) { return cd_cylinder_loss(t, 1e-14); }
static double clt(double t) { return cd_cylinder_loss_terms(t, 50); }
static double cls(double t) { return cd_cylinder_loss_short(t, 20); }
static double cltail(double t) { return cd_cylinder_loss_tail(t, 5); }
static double cp(double t) { return cd_cylinder_profile(0.3, t, 1, 0, 50); }
static double spx(double x) { return cd_sheet_profile(x, 0.05, 0.6, 0.5, 0.2, 50); }
static double cpr(double r) { return cd_cylinder_profile(r, 0.05, 1, 0, 50); }

static void test_crank_ranges(void) {
    static const struct { const char *name; fn_tau f; } fs[] = {
        {"cd_sheet_loss", sl}, {"cd_sheet_loss_terms", slt}, {"cd_sheet_loss_short", sls},
        {"cd_sheet_loss_tail", sltail}, {"cd_sheet_profile(tau)", sp}, {"cd_cylinder_loss", cl},
        {"cd_cylinder_loss_terms", clt}, {"cd_cylinder_loss_short", cls}, {"cd_cylinder_loss_tail", cltail},
        {"cd_cylinder_profile(tau)", cp}, {"cd_sheet_profile(xi)", spx}, {"cd_cylinder_profile(rho)", cpr},
        {"cd_ierfc", cd_ierfc}, {"cd_bessel_j0", cd_bessel_j0}, {"cd_bessel_j1", cd_bessel_j1},
    };
    static const double args[] = {-HUGE_VAL, -1e300, -1, -1e-300, -0.0, 0, 1e-300, 1e-8, 0.01, 0.3, 1, 2, 30,
                                  1e6, 1e150, 1e300, HUGE_VAL};
    size_t f, a;
    int bad = 0;
    for (f = 0; f < sizeof fs / sizeof fs[0]; ++f) {
        CHECK(isnan(fs[f].f(NAN)), "%s(NaN) is not NaN", fs[f].name);
        for (a = 0; a < sizeof args / sizeof args[0]; ++a)
            if (isnan(fs[f].f(args[a]))) {
                printf("  %s(%g) = NaN\n", fs[f].name, args[a]);
                ++bad;
            }
    }
    CHECK(bad == 0, "%d NaN results for arguments that are not NaN", bad);
    /* the documented values */
    CHECK(sl(-1) == 0 && slt(-1) == 0 && sls(-1) == 0 && cl(-1) == 0 && clt(-1) == 0 && cls(-1) == 0,
          "the loss before the start is 0");
    CHECK(sl(HUGE_VAL) == 1 && slt(HUGE_VAL) == 1 && sls(HUGE_VAL) == 1 && cl(HUGE_VAL) == 1 &&
              clt(HUGE_VAL) == 1 && cls(HUGE_VAL) == 1, "the loss at tau = inf is 1");
    CHECK(sltail(0) == HUGE_VAL && sltail(-1) == HUGE_VAL && sltail(HUGE_VAL) == 0 &&
              cltail(-1) == cltail(0) && cltail(HUGE_VAL) == 0, "the tail bounds at the ends");
    CHECK(sp(-1) == 0.6 && cp(-1) == 1 && fabs(sp(HUGE_VAL) - (0.5 + (0.2 - 0.5) * 0.3)) < 1e-15 && cp(HUGE_VAL) == 0,
          "the profiles before the start and at the end");
    CHECK(spx(-1) == 0.5 && spx(2) == 0.2 && cpr(2) == 0 && cpr(-0.4) == cpr(0.4),
          "the profiles outside the body, and rho < 0");
    CHECK(cd_ierfc(HUGE_VAL) == 0 && cd_ierfc(-HUGE_VAL) == HUGE_VAL, "ierfc at +-inf");
    CHECK(cd_bessel_j0(HUGE_VAL) == 0 && cd_bessel_j1(-HUGE_VAL) == 0, "J0, J1 at +-inf");
    CHECK(cd_bessel_j0_zero(0) == 0 && cd_bessel_j0_zero(INT_MIN) == 0, "no root n < 1: 0");
    CHECK(cd_bessel_j0_zero(INT_MAX) > 6.7e9 && isfinite(cd_bessel_j0_zero(INT_MAX)), "root INT_MAX");
    /* many terms asked for: those that underflow to 0 are skipped, the value is the same */
    CHECK(cd_sheet_loss_terms(1, INT_MAX) == cd_sheet_loss_terms(1, 100) &&
              cd_sheet_profile(0.3, 1, 0.6, 0.5, 0.2, INT_MAX) == cd_sheet_profile(0.3, 1, 0.6, 0.5, 0.2, 100) &&
              cd_sheet_loss_short(0.01, INT_MAX) == cd_sheet_loss_short(0.01, 100) &&
              cd_cylinder_loss_terms(1, INT_MAX) == cd_cylinder_loss_terms(1, 100) &&
              cd_cylinder_profile(0.3, 1, 1, 0, INT_MAX) == cd_cylinder_profile(0.3, 1, 1, 0, 100),
          "INT_MAX terms where all but a few underflow");
    CHECK(cd_sheet_loss_terms(0.1, 0) == 1 && cd_sheet_loss_terms(0.1, -5) == 1 &&
              cd_sheet_loss_tail(0.1, -5) == cd_sheet_loss_tail(0.1, 0) &&
              fabs(cd_sheet_loss_short(0.1, -2) - 4 * sqrt(0.1 / 3.14159265358979323846)) < 1e-15,
          "n <= 0: no terms");
}

/* Concentrations near DBL_MAX whose profile is finite: the series' coefficients
   (4 C0 / (n pi), 2 (C2 - C1) / (n pi), C1 - C0) overflowed, giving NaN (sheet) or
   +-inf (cylinder, sphere). Each profile is linear in the concentrations: C = C1 +
   (C0 - C1) P with P the profile of C0 = 1, C1 = 0 (the sheet's C2 likewise), which
   gives the reference from a unit profile. cd_sphere_loss_short(inf) was NaN; the
   sheet's and the cylinder's are 1 at tau = inf, and so is 6.21's limit. */
static void test_profiles_huge(void) {
    const double M = DBL_MAX / 2;
    double v, ref;
    v = cd_sheet_profile(0.5, 0.01, 1e308, 0, 0, 20);
    ref = 1e308 * cd_sheet_profile(0.5, 0.01, 1, 0, 0, 20);
    CHECK(v >= 0 && v <= 1e308 && fabs(v - ref) <= 1e-15 * 1e308, "sheet, C0 = 1e308: %.17g (ref %.17g)", v, ref);
    v = cd_sheet_profile(0.5, 0.01, 0, 0, 1e308, 20);
    ref = 1e308 * cd_sheet_profile(0.5, 0.01, 0, 0, 1, 20);
    CHECK(v >= 0 && v <= 1e308 && fabs(v - ref) <= 1e-15 * 1e308, "sheet, C2 = 1e308: %.17g (ref %.17g)", v, ref);
    v = cd_sheet_profile(0.3, 0.02, DBL_MAX, -DBL_MAX, DBL_MAX, 30);
    ref = DBL_MAX * (2 * cd_sheet_profile(0.3, 0.02, 1, 0, 1, 30) - 1);
    CHECK(fabs(v) <= DBL_MAX && fabs(v - ref) <= 1e-15 * DBL_MAX, "sheet, +-DBL_MAX: %.17g (ref %.17g)", v, ref);
    v = cd_cylinder_profile(0.5, 0.01, M, -M, 20);
    ref = M * (2 * cd_cylinder_profile(0.5, 0.01, 1, 0, 20) - 1);
    CHECK(fabs(v) <= M && fabs(v - ref) <= 1e-15 * M, "cylinder, +-DBL_MAX/2: %.17g (ref %.17g)", v, ref);
    v = cd_sphere_profile(0.5, 0.01, 1e308, -1e308, 20);
    ref = 1e308 * (1 - 2 * cd_sphere_profile(0.5, 0.01, 0, 1, 20));
    CHECK(fabs(v) <= 1e308 && fabs(v - ref) <= 1e-15 * 1e308, "sphere, +-1e308: %.17g (ref %.17g)", v, ref);
    /* ordinary values are summed as they are: scaling is exact, and not applied */
    CHECK(cd_sheet_profile(0.3, 0.02, 0.6, 0.5, 0.2, 30) * 0x1p-900 ==
              cd_sheet_profile(0.3, 0.02, 0.6 * 0x1p-900, 0.5 * 0x1p-900, 0.2 * 0x1p-900, 30),
          "a profile scales exactly by a power of two");
    v = cd_sphere_loss_short(HUGE_VAL, 3);
    CHECK(v == 1 && cd_sheet_loss_short(HUGE_VAL, 3) == 1 && cd_cylinder_loss_short(HUGE_VAL, 3) == 1,
          "the short-time losses at tau = inf: sphere %g", v);
    CHECK(cd_sphere_loss(HUGE_VAL, 1e-12) == 1 && isnan(cd_sphere_loss_short(NAN, 3)), "sphere at inf and NaN");
}

/* With an argument, only the group of that name runs. */
static const char *only;
#define RUN_GROUP(g) do { if (!only || !strcmp(only, #g)) RUN(g); } while (0)

/* An empty system needs no work block: every call that takes one accepts NULL and 0
   bytes (the sanitizers see no arithmetic on the NULL block). */
static void test_empty_null_work(void) {
    cd_system s = cd_default_system();
    double dt = 0;
    int m;
    CHECK(cd_work_bytes(&s, CD_EULER) == 0, "empty system: %zu work bytes", cd_work_bytes(&s, CD_EULER));
    CHECK(cd_stable_dt(&s, &dt) == CD_OK && dt == HUGE_VAL, "empty system: cd_stable_dt %g", dt);
    CHECK(cd_prepare(&s) == CD_OK, "empty system: cd_prepare");
    for (m = 0; m < 4; ++m) {
        CHECK(cd_step(&s, METHODS[m], 1.0) == CD_OK, "empty system: cd_step(%s)", NAMES[m]);
        CHECK(cd_advance(&s, METHODS[m], 1.0) == CD_OK, "empty system: cd_advance(%s)", NAMES[m]);
    }
}

int main(int argc, char **argv) {
    only = argc > 1 ? argv[1] : NULL;
    RUN_GROUP(test_null_system);
    RUN_GROUP(test_overflow_concentrations);
    RUN_GROUP(test_overflow_exposed);
    RUN_GROUP(test_overflow_unscale);
    RUN_GROUP(test_nan_after_prepare);
    RUN_GROUP(test_zero_step);
    RUN_GROUP(test_implicit_budget_any_dt);
    RUN_GROUP(test_rkl2_long);
    RUN_GROUP(test_work_block);
    RUN_GROUP(test_work_limits);
    RUN_GROUP(test_settings);
    RUN_GROUP(test_changed_after_prepare);
    RUN_GROUP(test_rows_corrupted);
    RUN_GROUP(test_tiny_measures);
    RUN_GROUP(test_stats_overflow);
    RUN_GROUP(test_crank_ranges);
    RUN_GROUP(test_profiles_huge);
    RUN_GROUP(test_empty_null_work);
    return check_summary();
}
