/* bench_lbm.c - throughput of lbm.h's fused stream-and-collide step (lbm_step) in
   million lattice updates per second (MLUPS), against the memory bandwidth of the
   same machine measured in the same run (STREAM triad).

   FINDINGS (AMD EPYC VM at 2.1 GHz, 2 vCPUs shared with five other jobs, so
   wall-clock medians move by up to 2x from run to run; gcc 12 -O2, no -march;
   medians of 7 on the 1024^2 grid; the triad itself gives 25-34 GB/s)
     MLUPS, 1024^2    before                        after                      roofline after
     gcc double       BGK 39, TRT 39, forced 39     BGK 84, TRT 84, forced 60  39 % TRT (42-44 % in
                                                                               other runs), 27 % forced
     gcc float        BGK 127, TRT 126, forced 128  BGK 158, TRT 164, forced 125  38 % TRT, 29 % forced
   (one quiet run, load 0.1, triad 31 GB/s; two busier runs gave TRT double
   35-42 -> 58-93, TRT float 91-139 -> 156-166. Best of 6 interleaved --size
   512 --quick runs: TRT double 42 -> 95, TRT float 147 -> 200.)
   What changed: (1) gcc -O2 did not vectorise the double kernel because the
   int reductions of the stability flags (neg |= !(rho > 0)) mix 32-bit ints
   with 64-bit doubles; the flags are now stored per cell and reduced in a
   short loop of their own, and the main loop vectorises 2 wide (the float
   kernel already vectorised 4 wide). (2) Without a body force the kernel drops
   the forcing terms (~110 instead of ~130 flops per update; bitwise the same
   numbers, the dropped terms are exact zeros). (3) In that kernel the last
   partial block of a row is computed by one more full block ending at the
   row's end (some cells twice, same values) so that it runs vectorised too
   (with a force this measured slower in float at 1024^2, so the forced
   kernel keeps its scalar remainder). Results are bitwise identical to the
   previous header (BGK, TRT, with and without force).
   WHAT BOUNDS IT (below the 60 % aim): arithmetic. In cache (--size 64) the
   double kernel runs at most ~92 MLUPS = 23 cycles per update at 2.1 GHz for
   ~110 flops: 4.8 flops per cycle against an SSE2 peak of 8 (no -march: 2
   doubles per instruction on two add and two multiply pipes, no FMA; the CPU
   has AVX2/AVX-512 and FMA that -O2 does not use), i.e. 60 % of the compute
   peak, with a division per cell. The compute ceiling, 2.1e9 x 8 / 110 =
   153 MLUPS = 79 % of a 28 GB/s roofline, is reached only at full SSE2
   throughput; 60 % of the roofline (117 MLUPS double) would need ~77 % of
   the SSE2 peak. Beyond that: -march=native (AVX2 + FMA, 4 wide), or more
   than one core. Float (4 wide) is bound the same way at ~2x the MLUPS.
   lbm_psm_map (1200 disks of radius 4.5-6.2 on 400 x 300): 4.96 -> 2.07 ms
   per call (the quiet run above; 4.7-5.0 -> 2.0 in 3 --quick runs each);
   1200 disks of radius 2 (a variant): 1.85 -> 0.6 ms. How: the eight sub-row half-widths sqrt(R^2 - py^2) are
   computed once per row of cells and disk and shared by the row's cells (the
   sub-centres inside are an interval: no 64 tests per rim cell, no
   floor/ceil calls), and the wrapped indices advance per row (one modulo per
   disk, not two per cell). The fractions are bitwise the same (checked on 6
   million rim cells; examples/crush_fluid's CSV is byte-identical).
   examples/crush_fluid (defaults, same sources, one run each, shared VM):
   lbm_step 53.3 -> 36.9 s (besides the kernel: a partially covered or porous
   cell whose eight neighbours all carry fluid now gathers its populations
   directly instead of through the bounce-back / edge tests of the general
   path, and lbm_equilibrium is written out per direction, same numbers),
   plate rows + lbm_psm_map 38.7 -> 16.6 s, all 98 -> 59 s (a later run
   under load: 84 s); its CSV is byte-identical to the one with the previous
   header.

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
   3. the same step with TRT and a body force (the kernel with Guo's forcing terms).
   4. lbm_psm_map on a 400 x 300 grid with 1200 disks (radii 4.5-6.2 cells) moved a
      little before each of 20 calls per repeat.
   Options: --quick (3 repeats, a third of the steps), --size N (N x N grid),
   --cpu-time (time with the thread's CPU clock; on a shared machine the wall clock
   counts the other jobs' time slices).
   Lines printed:
      bench: lbm_bgk_double VALUE MLUPS
      bench: lbm_bgk_double_bw VALUE GB/s roofline=PCT%
      (and trt, trt_forced; float in the float build),
      bench: lbm_psm_map_double VALUE ms/call (...), and "# " comment lines. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lbm.h"

#define REPEATS 7

/* --cpu-time: time with the thread's CPU clock instead of the wall clock (on a
   machine shared with other jobs the wall clock counts their time slices too) */
static int use_cpu_clock;

static double now(void) {
    struct timespec ts;
    clock_gettime(use_cpu_clock ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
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

static double lbm_mlups(int collision, double force, int nx, int ny, int steps, int quick, int *status) {
    size_t n = lbm_cells(nx, ny);
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real)), *rho = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_grid g = lbm_default_grid();
    double t[REPEATS];
    int r, s, x, y, reps = quick ? 3 : REPEATS;
    *status = LBM_OK;
    g.work_bytes = lbm_work_bytes(nx, ny);
    g.work = malloc(g.work_bytes);
    if (!g.work || !ux || !rho) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    lbm_attach(&g, nx, ny, NULL);
    g.collision = collision;
    g.tau = (lbm_real)0.8;
    g.force[0] = (lbm_real)force; /* != 0: the kernel with Guo's forcing terms */
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) {
            ux[(size_t)x + (size_t)nx * y] = (lbm_real)(0.05 + 0.01 * sin(6.283185307179586 * y / ny));
            rho[(size_t)x + (size_t)nx * y] = 1;
        }
    lbm_init_equilibrium(&g, rho, ux, NULL);
    *status = lbm_step(&g);
    for (r = 0; r < reps && *status == LBM_OK; ++r) {
        double t0 = now();
        for (s = 0; s < steps && *status == LBM_OK; ++s) *status = lbm_step(&g);
        t[r] = now() - t0;
    }
    free(g.work);
    free(ux);
    free(rho);
    return (double)n * steps / median(t, reps) / 1e6;
}

/* lbm_psm_map on a 400 x 300 grid (x periodic) under a hexagonal packing of 1200 disks
   of radius 4.5 to 6.2 cells (like examples/crush_fluid's sample), moved a little
   before every call; milliseconds per call (median) and ns per disk. */
static double psm_map_ms(int quick, double *ns_per_disk) {
    enum { NX = 400, NY = 300, ND = 1200 };
    static lbm_real X[ND], Y[ND], R[ND], fx[ND], fy[ND], tq[ND];
    size_t n = lbm_cells(NX, NY);
    lbm_real *frac = (lbm_real *)malloc(n * sizeof(lbm_real));
    unsigned char *type = (unsigned char *)calloc(n, 1);
    int *owner = (int *)malloc(n * sizeof(int)), q, r, k, reps = quick ? 3 : REPEATS, calls = 20, st = LBM_OK;
    double t[REPEATS];
    lbm_grid g = lbm_default_grid();
    lbm_disks d = lbm_default_disks();
    g.work_bytes = lbm_work_bytes(NX, NY);
    g.work = malloc(g.work_bytes);
    if (!g.work || !frac || !type || !owner) {
        fprintf(stderr, "bench_lbm: out of memory\n");
        exit(1);
    }
    for (q = 0; q < ND; ++q) { /* 40 per row, 30 rows, 13 cells apart */
        int i = q % 40, j = q / 40;
        X[q] = (lbm_real)(5 + 10.0 * i + 5.0 * (j % 2));
        Y[q] = (lbm_real)(6 + 9.5 * j);
        R[q] = (lbm_real)(4.5 + 1.7 * (double)((q * 7919) % 100) / 100.0);
    }
    d.n = ND;
    d.x = X;
    d.y = Y;
    d.r = R;
    d.fx = fx;
    d.fy = fy;
    d.torque = tq;
    lbm_attach(&g, NX, NY, type);
    for (r = 0; r < reps; ++r) {
        double t0 = now();
        for (k = 0; k < calls; ++k) {
            for (q = 0; q < ND; ++q) X[q] += (lbm_real)(0.013 * ((q % 3) - 1));
            st |= lbm_psm_map(&g, &d, type, frac, owner);
        }
        t[r] = now() - t0;
    }
    if (st) fprintf(stderr, "bench_lbm: psm map: %s\n", lbm_status_message(st));
    free(g.work);
    free(frac);
    free(type);
    free(owner);
    *ns_per_disk = median(t, reps) / calls / ND * 1e9;
    return median(t, reps) / calls * 1e3;
}

int main(int argc, char **argv) {
    int quick = 0, nx = 1024, ny = 1024, steps, m, st, a;
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--quick") == 0) quick = 1;
        else if (strcmp(argv[a], "--cpu-time") == 0) use_cpu_clock = 1;
        else if (strcmp(argv[a], "--size") == 0 && a + 1 < argc) nx = ny = atoi(argv[++a]);
    }
    if (nx < 8) nx = ny = 8;
    steps = (int)(10.0 * 1024 * 1024 / ((double)nx * ny)) * (quick ? 1 : 3);
    if (steps < 1) steps = 1;
    /* BENCH_LBM_TAG names a build's lines apart (make bench builds a -march=native one) */
#ifdef BENCH_LBM_TAG
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float_" BENCH_LBM_TAG : "double_" BENCH_LBM_TAG;
#else
    const char *type = sizeof(lbm_real) == sizeof(float) ? "float" : "double";
#endif
    double bw = triad_gbs((size_t)1 << 25, quick), bytes = 18.0 * (double)sizeof(lbm_real);
    printf("# STREAM triad (1 thread, 3 x 256 MiB, 24 B/element, no write-allocate): %.2f GB/s\n", bw);
    printf("# grid %d x %d periodic, %s, %.0f B/update counted (%.0f with write-allocate)\n", nx, ny, type,
           bytes, bytes * 1.5);
    for (m = 0; m < 3; ++m) {
        double mlups = lbm_mlups(m ? LBM_TRT : LBM_BGK, m == 2 ? 1e-7 : 0, nx, ny, steps, quick, &st);
        double gbs = mlups * 1e6 * bytes / 1e9;
        const char *name = m == 0 ? "bgk" : m == 1 ? "trt" : "trt_forced";
        if (st) {
            fprintf(stderr, "bench_lbm: %s\n", lbm_status_message(st));
            return 1;
        }
        printf("bench: lbm_%s_%s %.1f MLUPS\n", name, type, mlups);
        printf("bench: lbm_%s_%s_bw %.2f GB/s roofline=%.0f%%\n", name, type, gbs, 100 * gbs / bw);
        printf("# lbm_%s_%s with write-allocate on both sides: %.2f GB/s vs triad %.2f GB/s = %.0f%%\n", name, type,
               gbs * 1.5, bw * 32.0 / 24.0, 100 * (gbs * 1.5) / (bw * 32.0 / 24.0));
    }
    {
        double nsd, ms = psm_map_ms(quick, &nsd);
        printf("bench: lbm_psm_map_%s %.3f ms/call (400 x 300 grid, 1200 disks, %.0f ns per disk)\n", type, ms, nsd);
    }
    return 0;
}
