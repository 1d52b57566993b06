/* test_coaldiff_threads.c - coaldiff.h's steps give the same bits for any number
   of OpenMP threads. Built with -fopenmp (make test does, OPENMP_FLAGS); built
   without it, it says so and passes (the serial build is what every other test
   checks).

   A periodic hexagonal sheet of 68 x 300 disks (20,400: five blocks of the
   kernel's 4096 particles), its side rows exposed to an environment and a row in
   the middle fixed, a conductance per link and a measure per particle (and the
   uniform case), released_each set: every method steps it five times with 1, 2
   and 3 threads from the same state; the concentrations, released_each and the
   budgets must be identical bit for bit to the one-thread run, and the budget
   must close to round-off (held + released - rounding against the start). */
#include <stdlib.h>
#include <string.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#include "check.h"
#include "coaldiff.h"
#include "dem.h"

#define ROWS 68
#define COLS 300

#if defined(_OPENMP)
typedef struct run {
    cd_real *c;
    double *each;
    double released, rounding, held0, held;
    int status;
} run;

static double held_of(const cd_system *s) {
    double h = 0;
    int i;
    for (i = 0; i < s->p.n; ++i) h += (double)s->p.c[i] * (double)(s->p.measure ? s->p.measure[i] : s->p.measure_all);
    return h;
}

/* Five steps of method m on a fresh copy of the sheet, with threads threads. */
static run steps_with(cd_method m, int perlink, int threads) {
    static dem_real x[ROWS * COLS], y[ROWS * COLS];
    static int row[ROWS * COLS], li[3 * ROWS * COLS], lj[3 * ROWS * COLS];
    static cd_real meas[ROWS * COLS], g[3 * ROWS * COLS], k_env[ROWS * COLS], c_env[ROWS * COLS];
    static unsigned char role[ROWS * COLS];
    dem_hex h = dem_default_hex();
    cd_system s = cd_default_system();
    run r;
    int n = 0, nl = 0, i, k;
    unsigned seed = 99u;
    memset(&r, 0, sizeof r);
    h.rows = ROWS; h.cols = COLS; h.radius = 1; h.periodic_x = 1;
    if (dem_hex_counts(&h, &n, &nl) || nl > 3 * ROWS * COLS ||
        dem_hex_build(&h, x, y, row, n, li, lj, nl)) {
        r.status = -1;
        return r;
    }
    r.c = malloc(sizeof(cd_real) * (size_t)n);
    r.each = calloc((size_t)n, sizeof(double));
    for (i = 0; i < n; ++i) {
        seed = seed * 1664525u + 1013904223u;
        meas[i] = (cd_real)(dem_hex_cell_area(1) * (0.9 + 0.2 * (double)(seed >> 8) / 16777216.0));
        role[i] = (unsigned char)(row[i] == 0 || row[i] == ROWS - 1 ? CD_EXPOSED : row[i] == ROWS / 2 ? CD_FIXED : CD_FREE);
        k_env[i] = (cd_real)(role[i] == CD_EXPOSED ? 6.0 : 0.0);
        c_env[i] = (cd_real)0.1;
        r.c[i] = (cd_real)(0.3 + 0.5 * (double)(i % 97) / 97.0);
    }
    for (k = 0; k < nl; ++k) {
        seed = seed * 1664525u + 1013904223u;
        g[k] = (cd_real)(6.0 * (0.5 + (double)(seed >> 8) / 16777216.0));
    }
    s.p.n = n; s.p.c = r.c; s.p.role = role; s.p.k_env = k_env; s.p.c_env = c_env;
    s.p.measure = perlink ? meas : NULL; s.p.measure_all = (cd_real)dem_hex_cell_area(1);
    s.p.released_each = r.each;
    s.l.n = nl; s.l.i = li; s.l.j = lj; s.l.g = perlink ? g : NULL; s.l.g_all = 6;
    s.work_bytes = cd_work_bytes(&s, m);
    s.work = malloc(s.work_bytes);
#if defined(_OPENMP)
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
    r.status = cd_prepare(&s);
    r.held0 = held_of(&s);
    for (k = 0; k < 5 && r.status == CD_OK; ++k)
        r.status = cd_step(&s, m, (m == CD_EULER ? 1 : m == CD_RKL2 ? 4 : 10) * s.dt_max);
    r.released = s.released;
    r.rounding = s.rounding;
    r.held = held_of(&s);
    free(s.work);
    return r;
}

#endif

static void test_threads_same_bits(void) {
#if defined(_OPENMP)
    static const cd_method methods[4] = {CD_EULER, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
    static const char *names[4] = {"Euler", "RKL2", "backward Euler", "Crank-Nicolson"};
    int m, perlink, t;
    for (m = 0; m < 4; ++m)
        for (perlink = 0; perlink <= 1; ++perlink) {
            run one = steps_with(methods[m], perlink, 1);
            CHECK(one.status == CD_OK, "%s, perlink %d, 1 thread: %s", names[m], perlink,
                  one.status < 0 ? "sheet" : cd_status_message(one.status));
            CHECK(fabs(one.held + one.released - one.rounding - one.held0) <=
                      (sizeof(cd_real) < sizeof(double) ? 1e-6 : 1e-12) * one.held0,
                  "%s, perlink %d: budget off by %.3g", names[m], perlink,
                  (one.held + one.released - one.rounding - one.held0) / one.held0);
            for (t = 2; t <= 3; ++t) {
                run more = steps_with(methods[m], perlink, t);
                CHECK(more.status == CD_OK &&
                          memcmp(one.c, more.c, sizeof(cd_real) * ROWS * COLS) == 0 &&
                          memcmp(one.each, more.each, sizeof(double) * ROWS * COLS) == 0 &&
                          memcmp(&one.released, &more.released, sizeof(double)) == 0 &&
                          memcmp(&one.rounding, &more.rounding, sizeof(double)) == 0,
                      "%s, perlink %d: %d threads differ from 1", names[m], perlink, t);
                free(more.c);
                free(more.each);
            }
            free(one.c);
            free(one.each);
        }
#else
    printf("test_coaldiff_threads: built without OpenMP (-fopenmp): nothing to compare\n");
    CHECK(1, "serial build");
#endif
}

int main(void) {
    RUN(test_threads_same_bits);
    return check_summary();
}
