/* bench_links.c - throughput of coaldiff's link kernel (cd_step_euler) against
   the machine's own memory bandwidth, measured in the same run.

   FINDINGS (AMD EPYC Zen 5 VM, 2 vCPUs shared with other tenants, ~3.5 GHz,
   gcc 12 -O2; medians; hardware counters are not available in this VM -
   perf stat reports cycles/instructions "<not supported>" - so everything
   below is differential timing)
   - The step is NOT bound by DRAM bandwidth. Counted traffic is 16-20 GB/s
     in double (47-57 % of the 34.7 GB/s triad) and 12-14 GB/s in float
     (34-40 %). The same step on a 64 x 128 packing that fits in L2 is only
     ~15 % faster per link (0.69 vs 0.61 Glinks/s), and float, which moves
     35 % fewer bytes, is only ~10 % faster per link. (c and work, 8 MB each
     in double, also fit in the core's 32 MiB L3: only the 25 MB of link
     indices must come from DRAM every step.)
   - The link pass is ~72 % of the step, ~1.2 ns = ~4 cycles per link, bound
     by memory operations: 6 loads + 2 stores per link, of which dn[a] is
     read-modified-written by the ~3 consecutive links of particle a (a
     store-to-load-forwarding chain). Taken apart on the same data: gather
     only (4 loads/link) 2.6x faster than the pass, scatter only (4 loads +
     2 stores, with the read-modify-write) 1.4x, the scatter as plain stores
     (2 loads + 2 stores) 2.5x: the dn[] read-modify-write costs about as
     much as the whole gather.
   - The particle pass is ~24 %: in double it is divider bound (one division
     per particle, 1.2 ns/particle, ~4 cycles; the same multiply-by-reciprocal
     loop is 2.6x faster); in float it is bound by the s.rounding tracker
     (four float->double conversions and a dependent double chain per free
     particle: 1.2 ns/particle in L2 as well; 0.4 ns without the tracker,
     -DPK__NARROW=0), and its speed moved by up to 2x between builds with
     only code placement changed.
   - memset(work) is 2 % of the step.
   Measured proposals (bench/proto_kernel.h, step speedup over cd_step_euler
   in interleaved rounds; uniform double / perlink double / uniform float /
   perlink float), measured against the kernel as it was before "runacc" and
   "recip" were adopted in coaldiff.h (they now are: uniform double went from
   0.61 to 0.78-0.85 Glinks/s; the prototypes are kept as the record of what
   was tried, run them with sh bench/run.sh):
     runacc  keep dn[a] of the run of links sharing li[k] in a register:
             1.29 / 1.16 / 1.31 / 1.24; no API change, any link order.
     recip   multiply by 1/measure (1/measure_all hoisted; per-particle needs
             a stored 1/measure[i]): 1.18 / 1.07 / 1.07 / 1.02.
     zeroed  clear work[i] in the particle pass instead of the memset (needs a
             "work is clean" flag): 1.06 / 1.08 / 1.09 / 1.03.
     psums   four partial sums for released/rounding, (double)measure_all
             hoisted: 1.02 / 1.04 / 1.06 / 1.02.
     all     the four together: 1.65 / 1.37 / 1.42 / 1.23.
     pull    gather over a CSR adjacency (no scatter, API change): 1.27 /
             0.96 / 1.06 / 1.08: not better than runacc.
     band    single pass with a 4096-entry ring instead of work (traffic
             halved): 0.8 - 1.08: saving bytes does not help a core-bound
             kernel; it would matter only for a multi-threaded,
             bandwidth-bound step.
   Also tried, no effect beyond noise: offsetting work against c by 64 B-2 KiB
   (4K aliasing), -O3, -funroll-loops, -march=native, a two-accumulator pull.

   BUILD AND RUN (from the repository root; sh bench/run.sh, or make bench, does this)
     cc -std=c99 -O2 -o bench_links bench/bench_links.c bench/bench_links_float.c -lm
     ./bench_links [--quick] [--no-proto] [--double | --float]
   The micro-timings call coaldiff.h's internal passes cd__link_amounts and
   cd__apply_amounts(cd_system *, ...) directly: update link_bench_kernel.h
   if they change.

   WHAT IS MEASURED (every figure is the median over repeats)
   1. STREAM copy a[i] = b[i] and triad a[i] = b[i] + s c[i] on three arrays
      of 32 Mi doubles (256 MiB each, 768 MiB in all; the core's last-level
      cache is the 32 MiB L3 of its CCD, although getconf reports the 508 MiB
      of the whole socket, which a core cannot use; a size sweep shows the L3
      step at 24-48 MiB). Bytes counted as STREAM does: copy 16 B/element,
      triad 24 B/element. Write-allocate is not counted: a cached store first
      reads the line, so the hardware moves 24 (copy) and 32 (triad) B/element
      unless the stores are non-temporal (glibc's memcpy, which compilers may
      turn the copy loop into, uses non-temporal stores for large copies,
      so copy can come out higher than triad). Single thread, like the
      kernel. The triad figure is the roofline bandwidth below.
   2. cd_step_euler on a periodic hexagonal packing of 1024 x 1024 disks
      (dem_hex_build, r = 1; 1 048 576 particles, 3 143 680 links), top and
      bottom rows CD_FIXED, the rest CD_FREE, dt = s.dt_max:
        uniform: g NULL, g_all = 6; measure NULL, measure_all = dem_hex_cell_area(1)
        perlink: per-link g[k] and per-particle measure[i]
      in double (this file) and float (bench_links_float.c), >= 0.5 s per
      repeat. Glinks/s = links / (seconds per step) / 1e9.
      Counted bytes per step (compulsory traffic of the algorithm as coaldiff.h
      implements it; each array once per pass that touches it, cache re-use of
      the gathers c[i], c[j] and scatters work[i], work[j] not counted again;
      R = sizeof(cd_real), n particles, L links, int indices of 4 B):
        memset(work)    R n
        link pass       8 L (i, j) [+ R L g] + R n (c) + 2 R n (work read+write)
        particle pass   R n (work) + n (role) [+ R n measure] + 2 R n (c read+write)
        uniform = 7 R n + n + 8 L,    perlink = 8 R n + n + (8 + R) L
      roofline = (counted bytes / time) / triad bandwidth.
   3. Diagnostics: the three passes timed alone; the link pass without its
      scatter (gather only), without its gather (scatter only) and with the
      read-modify-write of the scatter replaced by plain stores (no memory
      dependency); the same step on a 64 x 128 packing that fits in L2.
   4. Prototypes of faster steps (bench/proto_kernel.h), timed next to a
      re-timing of the reference and checked against one reference step.
*/
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "link_bench.h"

/* the double kernel (coaldiff.h's default CD_REAL) */
#define LB_RUN_NAME run_links_double
#define LB_TYPE_NAME "double"
#include "link_bench_kernel.h"

double lb_now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int lb_cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double lb_median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, lb_cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ---- STREAM copy and triad --------------------------------------------------- */

#define LB_STREAM_N ((size_t)1 << 25) /* 32 Mi doubles = 256 MiB per array */
#define LB_STREAM_REPEATS 9

static void lb_copy(double *CD_RESTRICT a, const double *CD_RESTRICT b, size_t n) {
    size_t i;
    for (i = 0; i < n; ++i) a[i] = b[i];
}
static void lb_triad(double *CD_RESTRICT a, const double *CD_RESTRICT b, const double *CD_RESTRICT c,
                     double s, size_t n) {
    size_t i;
    for (i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}

/* returns the median triad bandwidth in GB/s, 0 on failure */
static double lb_stream(void) {
    size_t n = LB_STREAM_N, i;
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b), *c = malloc(n * sizeof *c);
    double tc[LB_STREAM_REPEATS], tt[LB_STREAM_REPEATS], copy, triad, s = 3.0, err = 0;
    int r;
    if (!a || !b || !c) {
        fprintf(stderr, "out of memory for STREAM\n");
        free(a); free(b); free(c);
        return 0;
    }
    for (i = 0; i < n; ++i) { a[i] = 0; b[i] = 1; c[i] = 2; } /* first touch: page faults out of the timing */
    lb_copy(a, b, n); /* warm-up */
    lb_triad(a, b, c, s, n);
    for (r = 0; r < LB_STREAM_REPEATS; ++r) { /* interleaved, as STREAM does */
        double t0 = lb_now();
        lb_copy(a, b, n);
        tc[r] = lb_now() - t0;
        t0 = lb_now();
        lb_triad(a, b, c, s, n);
        tt[r] = lb_now() - t0;
    }
    for (i = 0; i < n; i += 4097) err += a[i] - (b[i] + s * c[i]);
    copy = 16.0 * (double)n / lb_median(tc, LB_STREAM_REPEATS) * 1e-9;
    triad = 24.0 * (double)n / lb_median(tt, LB_STREAM_REPEATS) * 1e-9;
    printf("# STREAM: 3 arrays of %zu doubles (%zu MiB each), median of %d, single thread; "
           "copy 16 B/elem, triad 24 B/elem (write-allocate not counted)\n",
           n, n * sizeof(double) >> 20, LB_STREAM_REPEATS);
    printf("bench: stream_copy %.1f GB/s\n", copy);
    printf("bench: stream_triad %.1f GB/s\n", triad);
    printf("# roofline bandwidth = stream_triad = %.1f GB/s%s\n", triad, err != 0 ? " (CHECK FAILED)" : "");
    free(a); free(b); free(c);
    return err == 0 ? triad : 0;
}

int main(int argc, char **argv) {
    lb_opts o;
    int k, do_double = 1, do_float = 1;
    double t0 = lb_now();
    o.rows = 1024; o.cols = 1024;
    o.small_rows = 64; o.small_cols = 128;
    o.min_time = 0.5;
    o.micro_time = 0.12;
    o.repeats = 5;
    o.protos = 1;
    for (k = 1; k < argc; ++k) {
        if (!strcmp(argv[k], "--quick")) { o.micro_time = 0.05; }
        else if (!strcmp(argv[k], "--no-proto")) o.protos = 0;
        else if (!strcmp(argv[k], "--double")) do_float = 0;
        else if (!strcmp(argv[k], "--float")) do_double = 0;
        else {
            fprintf(stderr, "usage: %s [--quick] [--no-proto] [--double | --float]\n", argv[0]);
            return 2;
        }
    }
#if defined(__clang__)
    printf("# compiler: clang %s\n", __clang_version__);
#elif defined(__GNUC__)
    printf("# compiler: gcc %s\n", __VERSION__);
#endif
    printf("# all figures are medians of %d repeats (STREAM: %d); headline repeats >= %.2f s, "
           "micro-timings and prototypes >= %.2f s\n", o.repeats, LB_STREAM_REPEATS, o.min_time, o.micro_time);
    o.triad_gbs = lb_stream();
    if (!(o.triad_gbs > 0)) return 1;
    fflush(stdout);
    if (do_double && run_links_double(&o)) return 1;
    if (do_float && run_links_float(&o)) return 1;
    printf("# total benchmark time %.0f s\n", lb_now() - t0);
    return 0;
}
