/* bench_lbm.c - lbm.h's stream-and-collide step (lbm_step) in million lattice-cell
   updates per second (MLUPS), against the memory bandwidth measured in the same run
   (bench_util.h's yardstick: roofline = counted bytes / time / copy GB/s), and the
   cost of lbm_psm_map.

   WHAT IS MEASURED (medians of REPEATS = 7 repeats; --quick: 3)
   1. lbm_step on a periodic 1024 x 1024 grid (type = NULL: every cell fluid, so every
      interior cell takes the branch-free path), a uniform flow with a shear wave,
      tau = 0.8, BGK and TRT, each repeat STEPS steps; then TRT with a body force (the
      kernel with Guo's forcing terms). Bytes counted per update: the 9 populations
      read and the 9 written, 18 reals = 144 B (double), 72 B (float); a kernel whose
      stores allocate their lines (a second population array) moves 9 reals more per
      update than it counts, as the yardstick's copy moves 8 B more per element than
      it counts.
   2. lbm_psm_map on a 400 x 300 grid (x periodic) under 1200 disks of radius 4.5 to
      6.2 cells (a hexagonal arrangement like examples/crush_fluid's sample), moved a
      little before each of 20 calls per repeat.
   3. The work block per cell: lbm_work_bytes(nx, ny) / (nx ny).
   LINES (TYPE = double or float, with _native in the -march=native builds)
     bench: lbm_bgk_TYPE, lbm_trt_TYPE, lbm_trt_forced_TYPE   MLUPS
     bench: lbm_bgk_TYPE_bw, ...                              GB/s roofline=PCT%
     bench: lbm_psm_map_TYPE                                  ms/call
     bench: lbm_psm_map_TYPE_per_disk                         ns/disk
     bench: lbm_memory_TYPE                                   B/cell

   BUILD AND RUN (from the repository root; one binary per real type, make bench builds
   four: double, float, and both with -march=native -DBENCH_LBM_TAG='"native"')
     cc -std=c99 -O2 -I. bench/bench_lbm.c -o bench_lbm -lm
     cc -std=c99 -O2 -I. -DLBM_REAL=float bench/bench_lbm.c -o bench_lbm_float -lm
     ./bench_lbm [--quick] [--size N] [--cpu-time]
       --size N: an N x N grid instead of 1024 x 1024 (64: the kernel in cache)
       --cpu-time: this thread's CPU time instead of the wall clock */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "lbm.h"

#define REPEATS 7

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    return p;
}

/* MLUPS (the median), its repeats' summary in seconds per step */
static double lbm_mlups(int collision, double force, int nx, int ny, int steps, int reps, int *status,
                        bu_stats *t_out) {
    size_t n = lbm_cells(nx, ny);
    lbm_real *ux = (lbm_real *)xmalloc(n * sizeof(lbm_real)), *rho = (lbm_real *)xmalloc(n * sizeof(lbm_real));
    lbm_grid g = lbm_default_grid();
    double t[REPEATS];
    int r, s, x, y;
    g.work_bytes = lbm_work_bytes(nx, ny);
    g.work = xmalloc(g.work_bytes);
    memset(g.work, 0, g.work_bytes); /* every page touched before the timing */
    *status = lbm_attach(&g, nx, ny, NULL);
    g.collision = collision;
    g.tau = (lbm_real)0.8;
    g.force[0] = (lbm_real)force; /* != 0: the kernel with Guo's forcing terms */
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) {
            ux[(size_t)x + (size_t)nx * (size_t)y] = (lbm_real)(0.05 + 0.01 * sin(6.283185307179586 * y / ny));
            rho[(size_t)x + (size_t)nx * (size_t)y] = 1;
        }
    if (*status == LBM_OK) *status = lbm_init_equilibrium(&g, rho, ux, NULL);
    if (*status == LBM_OK) *status = lbm_step(&g); /* warm-up */
    for (r = 0; r < reps && *status == LBM_OK; ++r) {
        double t0 = bu_clock();
        for (s = 0; s < steps && *status == LBM_OK; ++s) *status = lbm_step(&g);
        t[r] = (bu_clock() - t0) / steps;
    }
    free(g.work);
    free(ux);
    free(rho);
    *t_out = bu_summary(t, reps);
    return (double)n / t_out->median / 1e6;
}

/* lbm_psm_map: milliseconds per call, the median; its repeats' summary */
static bu_stats psm_map(int reps) {
    enum { NX = 400, NY = 300, ND = 1200, CALLS = 20 };
    static lbm_real X[ND], Y[ND], R[ND], fx[ND], fy[ND], tq[ND];
    size_t n = lbm_cells(NX, NY);
    lbm_real *frac = (lbm_real *)xmalloc(n * sizeof(lbm_real));
    unsigned char *type = (unsigned char *)calloc(n, 1);
    int *owner = (int *)xmalloc(n * sizeof(int)), q, r, k, st = LBM_OK;
    double t[REPEATS];
    lbm_grid g = lbm_default_grid();
    lbm_disks d = lbm_default_disks();
    g.work_bytes = lbm_work_bytes(NX, NY);
    g.work = xmalloc(g.work_bytes);
    if (!type) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    for (q = 0; q < ND; ++q) { /* 40 per row, 30 rows */
        int i = q % 40, j = q / 40;
        X[q] = (lbm_real)(5 + 10.0 * i + 5.0 * (j % 2));
        Y[q] = (lbm_real)(6 + 9.5 * j);
        R[q] = (lbm_real)(4.5 + 1.7 * (double)((q * 7919) % 100) / 100.0);
    }
    d.n = ND; d.x = X; d.y = Y; d.r = R; d.fx = fx; d.fy = fy; d.torque = tq;
    st |= lbm_attach(&g, NX, NY, type);
    for (r = 0; r < reps; ++r) {
        double t0 = bu_clock();
        for (k = 0; k < CALLS; ++k) {
            for (q = 0; q < ND; ++q) X[q] += (lbm_real)(0.013 * ((q % 3) - 1));
            st |= lbm_psm_map(&g, &d, type, frac, owner);
        }
        t[r] = (bu_clock() - t0) / CALLS * 1e3;
    }
    if (st) fprintf(stderr, "bench_lbm: psm map: %s\n", lbm_status_message(st));
    free(g.work); free(frac); free(type); free(owner);
    return bu_summary(t, reps);
}

int main(int argc, char **argv) {
    int quick = 0, nx = 1024, ny = 1024, steps, m, st, a, reps;
    double bytes = 18.0 * (double)sizeof(lbm_real);
    char tag[32];
    /* BENCH_LBM_TAG names a build's lines apart (make bench builds a -march=native one) */
#ifdef BENCH_LBM_TAG
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float_" BENCH_LBM_TAG : "double_" BENCH_LBM_TAG;
#else
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float" : "double";
#endif
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--quick") == 0) quick = 1;
        else if (strcmp(argv[a], "--cpu-time") == 0) bu_set_cpu_clock(1);
        else if (strcmp(argv[a], "--size") == 0 && a + 1 < argc) nx = ny = atoi(argv[++a]);
        else {
            fprintf(stderr, "usage: %s [--quick] [--size N] [--cpu-time]\n", argv[0]);
            return 2;
        }
    }
    if (nx < 8) nx = ny = 8;
    reps = quick ? 3 : REPEATS;
    steps = (int)(10.0 * 1024 * 1024 / ((double)nx * ny)) * (quick ? 1 : 3);
    if (steps < 1) steps = 1;
    snprintf(tag, sizeof tag, "lbm_%s", type);
    bu_begin(tag);
    if (!bu_yardstick()->ok) return 1;
    printf("# %s: grid %d x %d periodic, %d steps per repeat, medians of %d; %.0f B per update counted\n", tag, nx,
           ny, steps, reps, bytes);
    for (m = 0; m < 3; ++m) {
        bu_stats t;
        double mlups = lbm_mlups(m ? LBM_TRT : LBM_BGK, m == 2 ? 1e-7 : 0, nx, ny, steps, reps, &st, &t);
        double gbs = mlups * 1e6 * bytes / 1e9;
        const char *name = m == 0 ? "bgk" : m == 1 ? "trt" : "trt_forced";
        if (st) {
            fprintf(stderr, "bench_lbm: %s\n", lbm_status_message(st));
            return 1;
        }
        printf("# lbm_%s_%s: %.4g ms per step, median (%.4g..%.4g)\n", name, type, t.median * 1e3, t.min * 1e3,
               t.max * 1e3);
        bu_report(mlups, "MLUPS", BU_NO_ROOFLINE, "lbm_%s_%s", name, type);
        bu_report(gbs, "GB/s", bu_roofline(gbs), "lbm_%s_%s_bw", name, type);
    }
    {
        bu_stats t = psm_map(reps);
        printf("# lbm_psm_map_%s: 400 x 300 grid, 1200 disks of radius 4.5 to 6.2 cells; %.4g ms per call, median "
               "(%.4g..%.4g)\n", type, t.median, t.min, t.max);
        bu_report(t.median, "ms/call", BU_NO_ROOFLINE, "lbm_psm_map_%s", type);
        bu_report(t.median / 1200 * 1e6, "ns/disk", BU_NO_ROOFLINE, "lbm_psm_map_%s_per_disk", type);
    }
    bu_report((double)lbm_work_bytes(nx, ny) / (double)lbm_cells(nx, ny), "B/cell", BU_NO_ROOFLINE, "lbm_memory_%s",
              type);
    bu_end();
    return 0;
}
