/* bench_lbm.c - throughput of lbm.h's fused stream-and-collide step (lbm_step) in
   million lattice updates per second (MLUPS), against the memory bandwidth of the
   same machine measured in the same run (STREAM triad).

   FINDINGS (AMD EPYC VM, 2 vCPUs shared with other tenants; gcc 12 / clang 14
   -O2, no -march; medians of 7; the triad itself moves between 25 and 34 GB/s
   from run to run on this VM)
     build          grid 1024^2           in cache (--size 64)   roofline
     gcc   double   BGK 37, TRT 38 MLUPS  38 / 36 MLUPS          21 %
     gcc   float    BGK 89, TRT 88 MLUPS  75 / 74 MLUPS          21 %
     clang double   BGK 51, TRT 48 MLUPS  72 / 72 MLUPS          24-25 %
     clang float    BGK 119, TRT 120      114 / 117 MLUPS        30-31 %
   The step is NOT bound by memory bandwidth: it runs as fast on a 64 x 64
   grid that lives in L1/L2 as on the 151 MB grid. It is bound by the
   arithmetic of the collision (~120 flops per update, one division, BGK run
   as TRT with omega- = omega+) at SSE2 width: gcc -O2 does not vectorise the
   kernel loop (its vectoriser gives up on the two int flag reductions that
   carry the stability check; without them -O3 vectorises it but it is no
   faster), clang -O2 vectorises it 2 wide (4 wide in float). ~95 cycles per
   update in double with gcc. To approach the roofline: -march with AVX2/FMA,
   a BGK-only kernel, or more than one core (the bandwidth a single core
   draws is not the limit). lbm_attach pads the 18 arrays 224 B apart
   modulo 4 KiB so the streams do not alias in the L1 sets; no effect could
   be measured above the noise here (the kernel is compute bound).

   BUILD AND RUN (from the repository root; one binary per real type)
     cc -std=c99 -O2 -I. bench/bench_lbm.c -o bench_lbm -lm
     cc -std=c99 -O2 -I. -DLBM_REAL=float bench/bench_lbm.c -o bench_lbm_float -lm
     ./bench_lbm [--quick] [--size N]; ./bench_lbm_float [--quick] [--size N]
     (--size N: an N x N grid instead of 1024 x 1024, e.g. 64 to time the kernel in cache)

   WHAT IS MEASURED (every figure is the median of REPEATS = 7 repeats)
   1. STREAM triad a[i] = b[i] + s c[i] on three arrays of 2^25 doubles (256 MiB
      each, far beyond the last-level cache), one thread. Bytes counted as STREAM
      does (24 B per element, write-allocate NOT counted).
   2. lbm_step on a periodic 1024 x 1024 grid (type = NULL: all fluid, so every
      interior cell takes the branch-free fast path; 2 x 9 x 1 Mi reals = 151 MB
      in double, 75 MB in float), uniform flow with a shear wave, tau = 0.8, for
      BGK and TRT. Each repeat runs STEPS steps. Bytes per update counted like
      the triad, without write-allocate: 9 reals read + 9 written (no cell type
      is read with type = NULL; with a type array add 1 byte) = 144 B (double),
      72 B (float). With write-allocate the hardware moves 9 more reals (216 /
      108 B), as the triad moves 32 B rather than 24; both ratios are printed.
      roofline = (MLUPS x bytes per update) / triad bandwidth.
   Lines printed:
      bench: lbm_bgk_double VALUE MLUPS
      bench: lbm_bgk_double_bw VALUE GB/s roofline=PCT%
      (and trt; float in the float build), and "# " comment lines. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lbm.h"

#define REPEATS 7

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}
static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double triad_gbs(size_t n, int quick) {
    double *a = (double *)malloc(n * sizeof(double)), *b = (double *)malloc(n * sizeof(double));
    double *c = (double *)malloc(n * sizeof(double)), t[REPEATS], s = 3.0, sink;
    size_t i;
    int r, reps = quick ? 3 : REPEATS;
    if (!a || !b || !c) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    for (i = 0; i < n; ++i) {
        a[i] = 0;
        b[i] = 1.0 + (double)(i & 7);
        c[i] = 2.0;
    }
    for (r = 0; r < reps; ++r) {
        double t0 = now();
        for (i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
        t[r] = now() - t0;
        s += 1e-3 * a[(size_t)r * 977 % n]; /* keep the loop from being hoisted */
    }
    sink = a[n / 3];
    if (sink == -1) printf("# %g\n", sink);
    free(a);
    free(b);
    free(c);
    return 24.0 * (double)n / median(t, reps) / 1e9;
}

static double lbm_mlups(int collision, int nx, int ny, int steps, int quick, int *status) {
    size_t n = lbm_cells(nx, ny);
    lbm_real *buf = (lbm_real *)malloc(lbm_population_reals(nx, ny) * sizeof(lbm_real));
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real)), *rho = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_grid g = lbm_default_grid();
    double t[REPEATS];
    int r, s, x, y, reps = quick ? 3 : REPEATS;
    *status = LBM_OK;
    if (!buf || !ux || !rho) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    lbm_attach(&g, nx, ny, buf, NULL);
    g.collision = collision;
    g.tau = (lbm_real)0.8;
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) {
            ux[(size_t)x + (size_t)nx * y] = (lbm_real)(0.05 + 0.01 * sin(6.283185307179586 * y / ny));
            rho[(size_t)x + (size_t)nx * y] = 1;
        }
    lbm_init_equilibrium(&g, rho, ux, NULL);
    for (x = 0; x < 9; ++x) memcpy(g.f_next[x], g.f[x], n * sizeof(lbm_real)); /* touch both buffers */
    *status = lbm_step(&g);
    for (r = 0; r < reps && *status == LBM_OK; ++r) {
        double t0 = now();
        for (s = 0; s < steps && *status == LBM_OK; ++s) *status = lbm_step(&g);
        t[r] = now() - t0;
    }
    free(buf);
    free(ux);
    free(rho);
    return (double)n * steps / median(t, reps) / 1e6;
}

int main(int argc, char **argv) {
    int quick = 0, nx = 1024, ny = 1024, steps, m, st, a;
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--quick") == 0) quick = 1;
        else if (strcmp(argv[a], "--size") == 0 && a + 1 < argc) nx = ny = atoi(argv[++a]);
    }
    if (nx < 8) nx = ny = 8;
    steps = (int)(10.0 * 1024 * 1024 / ((double)nx * ny)) * (quick ? 1 : 3);
    if (steps < 1) steps = 1;
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float" : "double";
    double bw = triad_gbs((size_t)1 << 25, quick), bytes = 18.0 * (double)sizeof(lbm_real);
    printf("# STREAM triad (1 thread, 3 x 256 MiB, 24 B/element, no write-allocate): %.2f GB/s\n", bw);
    printf("# grid %d x %d periodic, %s, %.0f B/update counted (%.0f with write-allocate)\n", nx, ny, type,
           bytes, bytes * 1.5);
    for (m = 0; m < 2; ++m) {
        double mlups = lbm_mlups(m ? LBM_TRT : LBM_BGK, nx, ny, steps, quick, &st), gbs = mlups * 1e6 * bytes / 1e9;
        const char *name = m ? "trt" : "bgk";
        if (st) {
            fprintf(stderr, "bench_lbm: %s\n", lbm_status_message(st));
            return 1;
        }
        printf("bench: lbm_%s_%s %.1f MLUPS\n", name, type, mlups);
        printf("bench: lbm_%s_%s_bw %.2f GB/s roofline=%.0f%%\n", name, type, gbs, 100 * gbs / bw);
        printf("# lbm_%s_%s with write-allocate on both sides: %.2f GB/s vs triad %.2f GB/s = %.0f%%\n", name, type,
               gbs * 1.5, bw * 32.0 / 24.0, 100 * (gbs * 1.5) / (bw * 32.0 / 24.0));
    }
    return 0;
}
