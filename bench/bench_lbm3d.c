/* bench_lbm3d.c - lbm.h's D3Q19 step (lbm_step3d) in million lattice-cell updates per
   second (MLUPS), against the memory bandwidth measured in the same run (bench_util.h's
   yardstick: roofline = counted bytes / time / copy GB/s).

   WHAT IS MEASURED (medians of REPEATS = 5 repeats; --quick: 3)
   On an N^3 grid (default N = 96, 885k cells: 269 MB of populations in double), tau = 0.8,
   a uniform flow with a shear wave:
     periodic   every face periodic, type = NULL: every row of plain fluid takes the fast
                kernel except its two end cells (x = 0, N - 1)
     duct       walls on the y and z faces (the boundary rows take the general path)
     general    the periodic box with one solid cell per row of x (at x = 0): no row is
                plain; the cells beside the solid ones take the general, per-direction
                path, the others the fast kernel in runs (what the runs save)
   each with BGK, and the periodic box also with TRT and a body force.
   Bytes counted per update: the 19 populations read and the 19 written, 38 reals =
   304 B (double), 152 B (float). The step streams in place (THE 3D GAS: one population
   set, each update writes the 19 places it read), so the stores hit lines already in
   the cache: no write-allocate, and these counted bytes are what the memory moves. The
   yardstick's copy (a[i] = b[i] + z, 16 B per element counted) pays a write-allocate
   the count leaves out, so a kernel without one can pass 100 %.
   LINES (TYPE = double or float)
     bench: lbm3d_periodic_bgk_TYPE, lbm3d_periodic_trt_forced_TYPE, lbm3d_duct_bgk_TYPE,
            lbm3d_general_bgk_TYPE                                MLUPS
     bench: the same with _bw                                     GB/s roofline=PCT%
     bench: lbm3d_memory_TYPE                                     B/cell

   BUILD AND RUN (from the repository root)
     cc -std=c99 -O2 -I. bench/bench_lbm3d.c -o bench_lbm3d -lm
     ./bench_lbm3d [--quick] [--size N] [--cpu-time]   (make build/bench_lbm3d; -DLBM_REAL=float: float;
     -O3 -march=native: make build/bench_lbm3d_native, build/bench_lbm3d_native_float) */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "lbm.h"

#define REPEATS 5
#ifndef BENCH_LBM3D_TAG
#define BENCH_LBM3D_TAG "" /* "_native": the lines of the -march=native build */
#endif

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "bench_lbm3d: out of memory\n");
        exit(1);
    }
    return p;
}

/* scene: 0 periodic, 1 duct, 2 general; MLUPS (median) */
static double mlups3d(int scene, int collision, double force, int N, int steps, int reps, int *status, bu_stats *ts) {
    size_t n = lbm_cells3d(N, N, N), c;
    lbm_real *ux = (lbm_real *)xmalloc(n * sizeof(lbm_real)), *rho = (lbm_real *)xmalloc(n * sizeof(lbm_real));
    unsigned char *type = (unsigned char *)xmalloc(n);
    lbm_grid3d g = lbm_default_grid3d();
    double t[REPEATS] = {0};
    int r, k, st;
    memset(type, 0, n);
    if (scene == 2)
        for (c = 0; c < n; c += (size_t)N) type[c] = LBM_SOLID;
    for (c = 0; c < n; ++c) {
        rho[c] = 1;
        ux[c] = (lbm_real)(0.05 + 0.01 * sin(2 * 3.14159265358979 * (double)(c / (size_t)N % (size_t)N) / N));
    }
    g.work_bytes = lbm_work_bytes3d(N, N, N);
    g.work = xmalloc(g.work_bytes);
    st = lbm_attach3d(&g, N, N, N, scene == 2 ? type : NULL);
    g.collision = collision;
    g.tau = (lbm_real)0.8;
    g.force[0] = (lbm_real)force;
    if (scene == 1) g.face[2].kind = g.face[3].kind = g.face[4].kind = g.face[5].kind = LBM_FACE_WALL;
    if (st == LBM_OK) st = lbm_init_equilibrium3d(&g, rho, ux, NULL, NULL);
    if (st == LBM_OK) st = lbm_step3d(&g); /* warm-up: pages touched */
    for (r = 0; r < reps && st == LBM_OK; ++r) {
        double t0 = bu_clock();
        for (k = 0; k < steps && st == LBM_OK; ++k) st = lbm_step3d(&g);
        t[r] = (bu_clock() - t0) / steps;
    }
    *status = st;
    *ts = bu_summary(t, reps);
    free(g.work);
    free(ux);
    free(rho);
    free(type);
    return st == LBM_OK ? (double)n / ts->median * 1e-6 : 0;
}

int main(int argc, char **argv) {
    int quick = 0, N = 96, steps, m, st, a, reps;
    double bytes = 38.0 * (double)sizeof(lbm_real);
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float" : "double";
    char tag[32];
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--quick") == 0) quick = 1;
        else if (strcmp(argv[a], "--cpu-time") == 0) bu_set_cpu_clock(1);
        else if (strcmp(argv[a], "--size") == 0 && a + 1 < argc) N = atoi(argv[++a]);
        else {
            fprintf(stderr, "usage: %s [--quick] [--size N] [--cpu-time]\n", argv[0]);
            return 2;
        }
    }
    if (N < 8) N = 8;
    reps = quick ? 3 : REPEATS;
    steps = (int)(2.0e6 / ((double)N * N * N)) + 1;
    snprintf(tag, sizeof tag, "lbm3d%s_%s", BENCH_LBM3D_TAG, type);
    bu_begin(tag);
    if (!bu_yardstick()->ok) return 1;
    printf("# %s: grid %d^3, %d steps per repeat, medians of %d; %.0f B per update counted\n", tag, N, steps, reps,
           bytes);
    for (m = 0; m < 4; ++m) {
        bu_stats t;
        int scene = m < 2 ? 0 : m - 1;
        double mlups = mlups3d(scene, m == 1 ? LBM_TRT : LBM_BGK, m == 1 ? 1e-6 : 0, N, steps, reps, &st, &t);
        double gbs = mlups * 1e6 * bytes / 1e9;
        const char *name = m == 0 ? "periodic_bgk" : m == 1 ? "periodic_trt_forced" : m == 2 ? "duct_bgk" : "general_bgk";
        if (st) {
            fprintf(stderr, "bench_lbm3d: %s\n", lbm_status_message(st));
            return 1;
        }
        printf("# lbm3d%s_%s_%s: %.4g ms per step, median (%.4g..%.4g)\n", BENCH_LBM3D_TAG, name, type, t.median * 1e3,
               t.min * 1e3, t.max * 1e3);
        bu_report(mlups, "MLUPS", BU_NO_ROOFLINE, "lbm3d%s_%s_%s", BENCH_LBM3D_TAG, name, type);
        bu_report(gbs, "GB/s", bu_roofline(gbs), "lbm3d%s_%s_%s_bw", BENCH_LBM3D_TAG, name, type);
    }
    bu_report((double)lbm_work_bytes3d(N, N, N) / (double)lbm_cells3d(N, N, N), "B/cell", BU_NO_ROOFLINE,
              "lbm3d%s_memory_%s", BENCH_LBM3D_TAG, type);
    bu_end();
    return 0;
}
