/* test_coaldiff_deep.c - cd_advance's Euler sub-steps taken several at a time in
   one pass over memory (coaldiff.h's deep pass, up to CD_EULER_DEPTH per pass)
   give the bits of the same sub-steps taken one at a time with cd_step.

   Systems: periodic hexagonal sheets (dem_hex_build: runs of the short form), and
   random banded graphs (each particle linked to a few of the next `band`
   particles, listed by first particle as the packing builders do, or shuffled:
   runs of one particle, the general gather), with random roles (free, fixed,
   exposed to an environment), uniform or per-link conductances and measures.
   For each, cd_advance(&s, CD_EULER, dt) with dt covering K = 2 .. 9 sub-steps
   against K calls of cd_step(&t, CD_EULER, h) on a copy, through the rows and
   through the link list (a copy whose rows are marked stale: cd__link_amounts,
   the kernel the rows reproduce; the other two step through the rows even
   where cd_prepare chose the link list for short runs), h the sub-step cd_advance
   documents (dt / K, lowered to the largest real value not above dt_max): the
   concentrations, released and rounding must be equal bit for bit, and
   last_iterations K. A fault (the amount released overflowing after a few
   sub-steps) must give the status, last_iterations and state of the one-at-a-time
   loop stopped at its first failing step. The budget must close (held + released
   - rounding against the start) to round-off.
   Built three ways (Makefile): double, CD_REAL float, and double with -fopenmp
   (then every case also with 2 threads, where the steps split the particles among
   the threads instead: the same bits). */
#include <stdlib.h>
#include <string.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#include "check.h"
#include "coaldiff.h"
#include "dem.h"

typedef struct sys {
    int n, nl;
    int *li, *lj;
    cd_real *c, *m, *g, *k_env, *c_env;
    unsigned char *role;
} sys;

static unsigned rng_state = 2024u;
static double unit(void) {
    rng_state = rng_state * 1664525u + 1013904223u;
    return (double)(rng_state >> 8) / 16777216.0;
}
static int below(int m) { return (int)(unit() * m) % m; }

static void sys_alloc(sys *y, int n, int nl) {
    y->n = n;
    y->nl = nl;
    y->li = malloc(sizeof(int) * (size_t)nl);
    y->lj = malloc(sizeof(int) * (size_t)nl);
    y->c = malloc(sizeof(cd_real) * (size_t)n);
    y->m = malloc(sizeof(cd_real) * (size_t)n);
    y->g = malloc(sizeof(cd_real) * (size_t)nl);
    y->k_env = malloc(sizeof(cd_real) * (size_t)n);
    y->c_env = malloc(sizeof(cd_real) * (size_t)n);
    y->role = malloc((size_t)n);
}
static void sys_free(sys *y) {
    free(y->li); free(y->lj); free(y->c); free(y->m); free(y->g); free(y->k_env); free(y->c_env); free(y->role);
}

/* Roles, concentrations, measures, conductances and environment at random; every
   particle in rows 0 and top (row given) or fixed_frac of them at random fixed. */
static void fill(sys *y, const int *row, int rows, double fixed_frac, double exposed_frac) {
    int i, k;
    for (i = 0; i < y->n; ++i) {
        double u = unit();
        int fixed = row ? (row[i] == 0 || row[i] == rows - 1) : u < fixed_frac;
        y->role[i] = (unsigned char)(fixed ? CD_FIXED : unit() < exposed_frac ? CD_EXPOSED : CD_FREE);
        y->c[i] = (cd_real)(fixed ? 0.2 + 0.3 * unit() : 0.4 + 0.6 * unit());
        y->m[i] = (cd_real)(3.0 + unit());
        y->k_env[i] = (cd_real)(0.5 + 2 * unit());
        y->c_env[i] = (cd_real)(0.1 * unit());
    }
    for (k = 0; k < y->nl; ++k) y->g[k] = (cd_real)(6 * (0.5 + unit()));
}

static int hex_sheet(sys *y, int rows, int cols) {
    dem_hex h = dem_default_hex();
    dem_real *px, *py;
    int *row, n = 0, nl = 0, st;
    h.rows = rows; h.cols = cols; h.radius = 1; h.periodic_x = 1;
    if (dem_hex_counts(&h, &n, &nl) != DEM_OK) return -1;
    sys_alloc(y, n, nl);
    px = malloc(sizeof(dem_real) * (size_t)n);
    py = malloc(sizeof(dem_real) * (size_t)n);
    row = malloc(sizeof(int) * (size_t)n);
    st = dem_hex_build(&h, px, py, row, n, y->li, y->lj, nl);
    if (st == DEM_OK) fill(y, row, rows, 0, 0.15);
    free(px); free(py); free(row);
    return st == DEM_OK ? 0 : -1;
}

/* Each particle linked to up to 5 distinct particles among the next band ones;
   shuffled: the links in random order (and random sides). */
static void banded(sys *y, int n, int band, int shuffled) {
    int i, k, nl = 0, cap = 5 * n;
    sys_alloc(y, n, cap);
    for (i = 0; i < n; ++i) {
        int d = below(6), e, taken[5];
        for (e = 0; e < d; ++e) {
            int o = 1 + below(band), f, dup = 0;
            for (f = 0; f < e; ++f) dup |= taken[f] == o;
            taken[e] = o;
            if (dup || i + o >= n) continue;
            y->li[nl] = i;
            y->lj[nl] = i + o;
            ++nl;
        }
    }
    y->nl = nl;
    if (shuffled)
        for (k = nl - 1; k > 0; --k) {
            int r = below(k + 1), a = y->li[k], b = y->lj[k];
            y->li[k] = y->li[r]; y->lj[k] = y->lj[r];
            if (unit() < 0.5) { y->li[r] = a; y->lj[r] = b; } else { y->li[r] = b; y->lj[r] = a; }
        }
    fill(y, NULL, 0, 0.1, 0.1);
}

static cd_system system_of(const sys *y, cd_real *c, int perlink) {
    cd_system s = cd_default_system();
    s.p.n = y->n; s.p.c = c; s.p.role = y->role; s.p.k_env = y->k_env; s.p.c_env = y->c_env;
    s.p.measure = perlink ? y->m : NULL;
    s.p.measure_all = (cd_real)3.5;
    s.l.n = y->nl; s.l.i = y->li; s.l.j = y->lj;
    s.l.g = perlink ? y->g : NULL;
    s.l.g_all = (cd_real)6;
    s.work_bytes = cd_work_bytes(&s, CD_EULER);
    s.work = calloc(1, s.work_bytes ? s.work_bytes : 1);
    return s;
}

static double held_of(const cd_system *s) {
    double h = 0;
    int i;
    for (i = 0; i < s->p.n; ++i)
        if (s->p.role[i] != CD_FIXED) h += (double)s->p.c[i] * (double)(s->p.measure ? s->p.measure[i] : s->p.measure_all);
    return h;
}

/* The sub-step cd_advance documents for dt: dt / K lowered until not above dt_max
   (by h eps, or to the next value down where that does not change it). */
static cd_real substep(double dt, int K, double dt_max) {
    double eps = sizeof(cd_real) < sizeof(double) ? (double)FLT_EPSILON : DBL_EPSILON;
    cd_real h = (cd_real)(dt / K);
    while ((double)h > dt_max) {
        cd_real next = (cd_real)((double)h - (double)h * eps);
        h = next < h ? next : (cd_real)(sizeof(cd_real) < sizeof(double) ? (double)nextafterf((float)h, 0.0f)
                                                                            : nextafter((double)h, 0.0));
    }
    return h;
}

static int threads_now(void) {
#if defined(_OPENMP)
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/* One case: calls of cd_advance over K sub-steps against cd_step one at a time. */
static void one_case(const sys *y, int perlink, int K, double frac, int calls, int budget, const char *what) {
    cd_real *c0 = malloc(sizeof(cd_real) * (size_t)y->n), *c1 = malloc(sizeof(cd_real) * (size_t)y->n);
    cd_real *c2 = malloc(sizeof(cd_real) * (size_t)y->n);
    cd_system a, b, l;
    double dt, total0;
    int call, k, st_a = CD_OK, st_b = CD_OK, st_l = CD_OK, iters_b = 0, iters_l = 0, same;
    memcpy(c0, y->c, sizeof(cd_real) * (size_t)y->n);
    memcpy(c1, y->c, sizeof(cd_real) * (size_t)y->n);
    memcpy(c2, y->c, sizeof(cd_real) * (size_t)y->n);
    a = system_of(y, c0, perlink);
    b = system_of(y, c1, perlink);
    l = system_of(y, c2, perlink);
    if (!CHECK((!budget || cd_check(&a, NULL) == CD_OK) && cd_prepare(&a) == CD_OK && cd_prepare(&b) == CD_OK &&
                   cd_prepare(&l) == CD_OK, "%s: set-up", what))
        goto done;
    ((cd__rows *)l.work)->magic = 0; /* l's rows stale: its steps read the link list */
    ((cd__rows *)a.work)->list = 0;  /* a and b step through the rows, short or not */
    ((cd__rows *)b.work)->list = 0;
    total0 = held_of(&a);
    dt = K * frac * a.dt_max;
    for (call = 0; call < calls && st_a == CD_OK; ++call) {
        cd_real h = substep(dt, (int)ceil(dt / a.dt_max), a.dt_max);
        int n_sub = (int)ceil(dt / a.dt_max);
        st_a = cd_advance(&a, CD_EULER, dt);
        for (k = 0, iters_b = 0; k < n_sub; ++k, ++iters_b)
            if ((st_b = cd_step(&b, CD_EULER, (double)h)) != CD_OK) break;
        for (k = 0, iters_l = 0; k < n_sub; ++k, ++iters_l)
            if ((st_l = cd_step(&l, CD_EULER, (double)h)) != CD_OK) break;
        CHECK(st_a == st_b && a.last_iterations == iters_b && st_l == st_b && iters_l == iters_b,
              "%s: status %d / %d / %d, sub-steps %d / %d / %d", what, st_a, st_b, st_l, a.last_iterations, iters_b,
              iters_l);
    }
    same = memcmp(c0, c1, sizeof(cd_real) * (size_t)y->n) == 0;
    CHECK(same && memcmp(&a.released, &b.released, sizeof(double)) == 0 &&
              memcmp(&a.rounding, &b.rounding, sizeof(double)) == 0,
          "%s: c %s, released %.17g / %.17g, rounding %.17g / %.17g", what, same ? "same" : "DIFFERS", a.released,
          b.released, a.rounding, b.rounding);
    same = memcmp(c0, c2, sizeof(cd_real) * (size_t)y->n) == 0;
    CHECK(same && memcmp(&a.released, &l.released, sizeof(double)) == 0 &&
              memcmp(&a.rounding, &l.rounding, sizeof(double)) == 0,
          "%s, link list: c %s, released %.17g / %.17g, rounding %.17g / %.17g", what, same ? "same" : "DIFFERS",
          a.released, l.released, a.rounding, l.rounding);
    if (budget && st_a == CD_OK)
        CHECK_REL(held_of(&a) + a.released - a.rounding, total0, sizeof(cd_real) < sizeof(double) ? 1e-5 : 1e-12,
                  "budget closes");
done:
    free(a.work); free(b.work); free(l.work); free(c0); free(c1); free(c2);
}

static void cases(const sys *y, const char *name) {
    static const int Ks[] = {2, 3, 4, 5, 7, 9};
    char what[160];
    int perlink, t, nt = threads_now() > 1 ? 2 : 1, th;
    for (th = 0; th < nt; ++th) {
#if defined(_OPENMP)
        omp_set_num_threads(th == 0 ? 1 : 2);
#endif
        for (perlink = 0; perlink <= 1; ++perlink)
            for (t = 0; t < (int)(sizeof Ks / sizeof Ks[0]); ++t) {
                sprintf(what, "%s %s K=%d threads=%d", name, perlink ? "perlink" : "uniform", Ks[t], th + 1);
                one_case(y, perlink, Ks[t], t % 2 ? 0.73 : 1.0, 2, 1, what);
            }
    }
#if defined(_OPENMP)
    omp_set_num_threads(nt);
#endif
}

static void test_sheets(void) {
    sys y;
    if (CHECK(hex_sheet(&y, 68, 300) == 0, "sheet 68 x 300")) cases(&y, "sheet 68x300");
    sys_free(&y);
    if (CHECK(hex_sheet(&y, 12, 700) == 0, "sheet 12 x 700")) cases(&y, "sheet 12x700");
    sys_free(&y);
    if (CHECK(hex_sheet(&y, 68, 30) == 0, "sheet 68 x 30")) cases(&y, "sheet 68x30");
    sys_free(&y);
}

static void test_banded(void) {
    static const int bands[] = {40, 300, 1500};
    char name[64];
    int b, shuffled;
    for (b = 0; b < 3; ++b)
        for (shuffled = 0; shuffled <= 1; ++shuffled) {
            sys y;
            banded(&y, 9000 + below(6000), bands[b], shuffled);
            sprintf(name, "banded %d%s n=%d", bands[b], shuffled ? " shuffled" : "", y.n);
            cases(&y, name);
            sys_free(&y);
        }
}

/* Exposed particles whose environment is so far below them that the amount
   released overflows after a few sub-steps (in double; in float, where the
   release is summed in double, an environment at -inf: the first sub-step's
   amounts): the fault, where and as the one-at-a-time loop meets it. */
static void test_fault(void) {
    sys y;
    int i, K;
    char what[96];
    banded(&y, 12000, 100, 0);
    for (i = 0; i < y.n; ++i)
        if (y.role[i] == CD_EXPOSED) y.c_env[i] = (cd_real)(sizeof(cd_real) < sizeof(double) ? -HUGE_VAL : -1e306);
    for (K = 2; K <= 9; K += 3) {
        sprintf(what, "fault K=%d", K);
        one_case(&y, 1, K, 1.0, 3, 0, what);
    }
    sys_free(&y);
}

int main(void) {
    printf("# CD_EULER_DEPTH %d, sizeof(cd_real) %d, %d thread(s)\n", CD_EULER_DEPTH, (int)sizeof(cd_real),
           threads_now());
    RUN(test_sheets);
    RUN(test_banded);
    RUN(test_fault);
    return check_summary();
}
