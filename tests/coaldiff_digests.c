/* coaldiff_digests.c - digests of what coaldiff.h's steps write, for
   tests/test_threads.sh, which builds this file twice (serially and with
   -fopenmp) and requires the serial build's digests, the OpenMP build's on 1
   thread and its on 2 threads to be the same, case by case: a thread that
   changes one bit of a result changes its digest.

   The sheet: tests/test_coaldiff_threads.c's (a periodic hexagonal sheet of
   68 x 300 disks, 20,400: five blocks of the kernel's 4096 particles; side rows
   exposed to an environment, a row in the middle fixed; random conductances and
   measures, or the uniform ones). Each case steps it from the same state:
     METHOD  euler (cd_step at dt_max), advance (cd_advance, CD_EULER, 3.5 dt_max:
             four sub-steps), rkl2 (4 dt_max), rkl2_advance (cd_advance, CD_RKL2,
             40 dt_max), backward_euler and crank_nicolson (10 dt_max)
     PERLINK 0: g and measure NULL; 1: one per link and per particle
     EACH    0: released_each NULL; 1: kept
   five calls each. The digest (64-bit FNV-1a) covers every concentration,
   released_each (when kept), released, rounding and last_iterations. Each run
   also checks its status and that the budget closes to round-off (held +
   released - rounding against the start), so the digests are of working steps.
   OUTPUT, one line per case and thread count (1 without OpenMP; 1 and 2 with):
     digest METHOD PERLINK EACH THREADS HEX
   then "N passed, N failed" (the statuses and budgets). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#include "coaldiff.h"
#include "dem.h"

#define ROWS 68
#define COLS 300

static unsigned long long fnv(unsigned long long h, const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    size_t k;
    for (k = 0; k < n; ++k) h = (h ^ b[k]) * 1099511628211ULL;
    return h;
}

static double held_of(const cd_system *s) {
    double h = 0;
    int i;
    for (i = 0; i < s->p.n; ++i)
        if (s->p.role[i] != CD_FIXED)
            h += (double)s->p.c[i] * (double)(s->p.measure ? s->p.measure[i] : s->p.measure_all);
    return h;
}

/* Five calls of case (m, perlink, each) on threads threads; its digest, *ok 0 on a
   failed call or a budget that does not close. */
static unsigned long long run_case(int m, int perlink, int each, int threads, int *ok) {
    static dem_real x[ROWS * COLS], y[ROWS * COLS];
    static int row[ROWS * COLS], li[3 * ROWS * COLS], lj[3 * ROWS * COLS];
    static cd_real meas[ROWS * COLS], g[3 * ROWS * COLS], k_env[ROWS * COLS], c_env[ROWS * COLS];
    static cd_real c[ROWS * COLS];
    static double rel[ROWS * COLS];
    static unsigned char role[ROWS * COLS];
    static const cd_method method[6] = {CD_EULER, CD_EULER, CD_RKL2, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
    static const double factor[6] = {1, 3.5, 4, 40, 10, 10};
    dem_hex h = dem_default_hex();
    cd_system s = cd_default_system();
    unsigned long long d = 14695981039346656037ULL;
    double held0, drift;
    int n = 0, nl = 0, i, k, st = CD_OK;
    unsigned seed = 99u;
    h.rows = ROWS; h.cols = COLS; h.radius = 1; h.periodic_x = 1;
    if (dem_hex_counts(&h, &n, &nl) || nl > 3 * ROWS * COLS || dem_hex_build(&h, x, y, row, n, li, lj, nl)) {
        *ok = 0;
        return 0;
    }
    for (i = 0; i < n; ++i) {
        seed = seed * 1664525u + 1013904223u;
        meas[i] = (cd_real)(dem_hex_cell_area(1) * (0.9 + 0.2 * (double)(seed >> 8) / 16777216.0));
        role[i] = (unsigned char)(row[i] == 0 || row[i] == ROWS - 1 ? CD_EXPOSED : row[i] == ROWS / 2 ? CD_FIXED : CD_FREE);
        k_env[i] = (cd_real)(role[i] == CD_EXPOSED ? 6.0 : 0.0);
        c_env[i] = (cd_real)0.1;
        c[i] = (cd_real)(0.3 + 0.5 * (double)(i % 97) / 97.0);
        rel[i] = 0;
    }
    for (k = 0; k < nl; ++k) {
        seed = seed * 1664525u + 1013904223u;
        g[k] = (cd_real)(6.0 * (0.5 + (double)(seed >> 8) / 16777216.0));
    }
    s.p.n = n; s.p.c = c; s.p.role = role; s.p.k_env = k_env; s.p.c_env = c_env;
    s.p.measure = perlink ? meas : NULL; s.p.measure_all = (cd_real)dem_hex_cell_area(1);
    s.p.released_each = each ? rel : NULL;
    s.l.n = nl; s.l.i = li; s.l.j = lj; s.l.g = perlink ? g : NULL; s.l.g_all = 6;
    s.work_bytes = cd_work_bytes(&s, method[m]);
    s.work = malloc(s.work_bytes);
#if defined(_OPENMP)
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    if (s.work) st = cd_prepare(&s);
    held0 = held_of(&s);
    for (k = 0; k < 5 && st == CD_OK && s.work; ++k) {
        double dt = factor[m] * s.dt_max;
        st = m == 1 || m == 3 ? cd_advance(&s, method[m], dt) : cd_step(&s, method[m], dt);
    }
    drift = held_of(&s) + s.released - s.rounding - held0;
    *ok = s.work && st == CD_OK && fabs(drift) <= (sizeof(cd_real) < sizeof(double) ? 1e-6 : 1e-12) * held0;
    if (!*ok) printf("# case %d %d %d on %d threads: %s, budget off by %.3g\n", m, perlink, each, threads,
                     s.work ? cd_status_message(st) : "out of memory", drift / held0);
    d = fnv(d, c, sizeof(cd_real) * (size_t)n);
    if (each) d = fnv(d, rel, sizeof(double) * (size_t)n);
    d = fnv(d, &s.released, sizeof s.released);
    d = fnv(d, &s.rounding, sizeof s.rounding);
    d = fnv(d, &s.last_iterations, sizeof s.last_iterations);
    free(s.work);
    return d;
}

int main(void) {
    static const char *names[6] = {"euler", "advance", "rkl2", "rkl2_advance", "backward_euler", "crank_nicolson"};
    int m, perlink, each, t, ok, passed = 0, failed = 0, most = 1;
#if defined(_OPENMP)
    most = 2;
#endif
    for (m = 0; m < 6; ++m)
        for (perlink = 0; perlink <= 1; ++perlink)
            for (each = 0; each <= 1; ++each)
                for (t = 1; t <= most; ++t) {
                    unsigned long long d = run_case(m, perlink, each, t, &ok);
                    printf("digest %s %d %d %d %016llx\n", names[m], perlink, each, t, d);
                    if (ok) ++passed;
                    else ++failed;
                }
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
