/* dem_profile.c - dem_step alone on bench_dem's crushing sample, for profilers
   (valgrind --tool=callgrind --toggle-collect=dem_step, perf record): no
   diffusion, no timing loops around it; prints the CPU time per particle-step
   of each repeat (the figure other jobs on the cores change least) and a
   digest of the state, to compare builds bit for bit.
     cc -std=c99 -O2 -g -I. bench/dem_profile.c -o dem_profile -lm
     ./dem_profile [ROWS COLS STEPS REPEATS]    (default 68 30 1000 1: 2006 disks)
     valgrind --tool=callgrind --toggle-collect=dem_step ./dem_profile 68 30 200 1
   (3 warm-up steps come before the timed ones: 203 calls of dem_step there). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "coaldiff.h"
#include "dem.h"
#include "bench_sample.h"

static double dp_cpu(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* FNV-1a over the bytes of n reals */
static unsigned long long dp_hash(unsigned long long h, const dem_real *v, int n) {
    const unsigned char *u = (const unsigned char *)v;
    size_t k;
    for (k = 0; k < (size_t)n * sizeof(dem_real); ++k) { h ^= u[k]; h *= 1099511628211ULL; }
    return h;
}

int main(int argc, char **argv) {
    int rows = argc > 1 ? atoi(argv[1]) : 68, cols = argc > 2 ? atoi(argv[2]) : 30;
    long steps = argc > 3 ? atol(argv[3]) : 1000, k;
    int reps = argc > 4 ? atoi(argv[4]) : 1, r, st = DEM_OK;
    bs_spec sp;
    bs_sample b;
    unsigned long long h = 1469598103934665603ULL;
    double dt, t0;
    if (rows < 2 || cols < 2 || steps < 1 || reps < 1) {
        fprintf(stderr, "usage: dem_profile [ROWS COLS STEPS REPEATS] (each at least 2, 2, 1, 1)\n");
        return 2;
    }
    sp = bs_spec_esys(rows, cols);
    if (bs_build(&b, &sp)) { bs_free(&b); return 1; }
    dt = 0.1 * b.dt_crit;
    for (k = 0; k < 3 && st == DEM_OK; ++k) st = dem_step(&b.s, dt);
    for (r = 0; r < reps && st == DEM_OK; ++r) {
        t0 = dp_cpu();
        for (k = 0; k < steps && st == DEM_OK; ++k) st = dem_step(&b.s, dt);
        t0 = dp_cpu() - t0;
        printf("repeat %d: %.1f ns per particle-step (CPU time)\n", r, t0 / (double)steps / b.n * 1e9);
    }
    if (st != DEM_OK) { fprintf(stderr, "dem_step: %s\n", dem_status_message(st)); bs_free(&b); return 1; }
    h = dp_hash(h, b.x, b.n); h = dp_hash(h, b.y, b.n); h = dp_hash(h, b.vx, b.n); h = dp_hash(h, b.vy, b.n);
    h = dp_hash(h, b.th, b.n); h = dp_hash(h, b.om, b.n); h = dp_hash(h, b.fx, b.n); h = dp_hash(h, b.fy, b.n);
    h = dp_hash(h, b.tq, b.n); h = dp_hash(h, b.cut, b.s.c.n);
    printf("n = %d, bonds = %d, list = %d, rebuilds %ld, bonds broken %ld; digest %016llx\n", b.n, b.nb, b.s.c.n,
           b.s.rebuilds, b.s.n_broken_total, h);
    bs_free(&b);
    return 0;
}
