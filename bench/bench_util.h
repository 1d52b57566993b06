/* bench_util.h - what every coaldiff benchmark shares: monotonic clocks, repeated
   timings with their median, minimum and maximum, the memory-bandwidth yardstick that
   every roofline= figure is measured against, and the one way a figure is printed
   (and appended to a CSV file).

   USE
     Define _POSIX_C_SOURCE (200809L) before any include. In exactly one translation
     unit of a program:
         #define BENCH_UTIL_IMPLEMENTATION
         #include "bench_util.h"
     in every other one the include alone (the declarations): a program has one clock
     setting, one yardstick and one CSV, however many translation units it has.

   API (in the order a benchmark calls it)
     bu_begin(tag)          prints "# TAG: compiler, clock, load average" (the machine's
                            state at the start); tag names the yardstick's lines
     bu_set_cpu_clock(on)   bu_clock() (and bu_time) use this thread's CPU time instead
                            of the monotonic wall clock
     bu_now()               CLOCK_MONOTONIC, s
     bu_cpu_now()           CLOCK_THREAD_CPUTIME_ID, s: leaves out the time slices that
                            other jobs on a shared core take (cache sharing still counts)
     bu_clock()             whichever of the two bu_set_cpu_clock chose (wall by default)
     bu_summary(v, n)       median, minimum and maximum of n values (v is not changed)
     bu_time(f, ctx, seconds, repeats)
                            seconds per call of f(ctx): one warm-up call, the number of
                            calls that take about `seconds` found by doubling, then
                            `repeats` repeats of that many calls; their summary
     bu_yardstick()         the bandwidth yardstick, measured at the first call (its
                            lines printed then) and returned unchanged after
     bu_roofline(gbs)       100 x gbs / the yardstick's roofline bandwidth (measures it
                            first if need be)
     bu_yardstick_threads(nt)
                            the same copy and triad on nt OpenMP threads (built with
                            -fopenmp; without it .ok = 0 and nothing is printed), each
                            thread its own contiguous share of the three arrays (its
                            pages first touched by that thread), timed on the wall
                            clock between barriers; measured at the first call for
                            that nt (at most BU_THREADS_MAX), its lines printed then:
                            "stream_copy_threadsNT_TAG", "stream_triad_threadsNT_TAG"
     bu_roofline_threads(gbs, nt)
                            100 x gbs / bu_yardstick_threads(nt)'s copy figure
     bu_report(value, unit, roofline_pct, name_fmt, ...)
                            prints "bench: NAME VALUE UNIT" and " roofline=PCT%" when
                            roofline_pct >= 0 (BU_NO_ROOFLINE: none), and appends
                            "name,value,unit,roofline_pct" to the file named by the
                            environment variable BENCH_CSV (when set and not empty;
                            the header row first if the file is empty or new)
     bu_end()               prints "# TAG: total N s, load average ..."

   THE YARDSTICK (one definition for every benchmark)
     Three arrays of doubles, each BU_ARRAY_BYTES = 8 x the last-level cache, at least
     64 MiB and at most 512 MiB (so the three are >= 24 x the cache: every pass comes
     from memory). The last-level cache is the largest data or unified cache listed in
     /sys/devices/system/cpu/cpu0/cache (the cache one core sees); without /sys,
     sysconf(_SC_LEVEL3_CACHE_SIZE) or _SC_LEVEL2_CACHE_SIZE (a VM may report its host's
     whole socket there); without either, 32 MiB is assumed. One thread, like the
     kernels (bu_yardstick_threads: the same arrays shared out among N threads, for
     the threaded kernels of bench_threads.c). Pages are touched before the timing; then 9 rounds of copy then triad;
     medians, timed with bu_clock() like the kernels (with bu_set_cpu_clock(1) both are
     this thread's CPU time, so a loaded machine slows neither side of the ratio alone).
       copy   a[i] = b[i] + z    counted 16 B per element
       triad  a[i] = b[i] + s c[i]  counted 24 B per element
     z is 0.0 read at run time (b + 0.0 is not an identity for b = -0.0, so the compiler
     keeps the add): a bare a[i] = b[i] may become a call to memcpy, whose non-temporal
     stores for large copies would measure something no kernel here does. Bytes are
     counted as STREAM counts them: the arrays' reads and writes; the read of a line that
     a cached store makes first (write-allocate) is not counted, so the hardware moves 24
     and 32 B per element. THE ROOFLINE BANDWIDTH IS THE COPY FIGURE: roofline=PCT% =
     100 x (the kernel's counted bytes / its time) / copy GB/s, the kernel's bytes counted
     the same way (each array once per pass that reads or writes it, no write-allocate).
     A kernel whose working set fits in the cache, or whose stores do not allocate, can
     read above 100%.

   LINES: "bench: NAME VALUE UNIT [roofline=PCT%]": NAME is [A-Za-z0-9_], UNIT has no space
   or comma; VALUE is printed with 4 significant digits (whole numbers from 1e4 up). */
#ifndef BENCH_UTIL_H
#define BENCH_UTIL_H

#include <stddef.h>

#define BU_NO_ROOFLINE (-1.0)
#define BU_THREADS_MAX 16

typedef struct bu_stats {
    double median, min, max;
    int n;
} bu_stats;

typedef struct bu_bandwidth {
    double copy_gbs, triad_gbs;        /* medians, GB/s (1e9 B/s) */
    double copy_min, copy_max, triad_min, triad_max;
    size_t array_bytes, llc_bytes;     /* each of the three arrays; the last-level cache */
    const char *llc_source;            /* where llc_bytes came from */
    int ok;                            /* 0: out of memory or the check failed */
} bu_bandwidth;

typedef void (*bu_fn)(void *ctx);

#if defined(__GNUC__) || defined(__clang__)
#define BU__PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define BU__PRINTF(f, a)
#endif

void bu_begin(const char *tag);
void bu_set_cpu_clock(int on);
double bu_now(void);
double bu_cpu_now(void);
double bu_clock(void);
bu_stats bu_summary(const double *v, int n);
bu_stats bu_time(bu_fn f, void *ctx, double seconds, int repeats);
const bu_bandwidth *bu_yardstick(void);
double bu_roofline(double gbs);
const bu_bandwidth *bu_yardstick_threads(int nt);
double bu_roofline_threads(double gbs, int nt);
void bu_report(double value, const char *unit, double roofline_pct, const char *name_fmt, ...) BU__PRINTF(4, 5);
void bu_end(void);

#endif /* BENCH_UTIL_H */

#ifdef BENCH_UTIL_IMPLEMENTATION
#ifndef BENCH_UTIL_IMPLEMENTED
#define BENCH_UTIL_IMPLEMENTED

#if !defined(_POSIX_C_SOURCE) || _POSIX_C_SOURCE < 199309L
#error "define _POSIX_C_SOURCE 200809L before any include (clock_gettime, sysconf)"
#endif

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#define BU__REPEATS_MAX 64
#define BU__YARD_ROUNDS 9
#define BU__MIB ((size_t)1 << 20)

static const char *bu__tag = "bench";
static int bu__cpu;
static double bu__t0;
static bu_bandwidth bu__bw;
static int bu__bw_done;

static double bu__seconds(clockid_t id) {
    struct timespec t;
    clock_gettime(id, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

double bu_now(void) { return bu__seconds(CLOCK_MONOTONIC); }
double bu_cpu_now(void) { return bu__seconds(CLOCK_THREAD_CPUTIME_ID); }
double bu_clock(void) { return bu__cpu ? bu_cpu_now() : bu_now(); }
void bu_set_cpu_clock(int on) { bu__cpu = on != 0; }

/* the first line of /proc/loadavg's three averages, or "unknown" */
static void bu__loadavg(char *out, size_t cap) {
    FILE *f = fopen("/proc/loadavg", "r");
    double a = 0, b = 0, c = 0;
    if (f && fscanf(f, "%lf %lf %lf", &a, &b, &c) == 3)
        snprintf(out, cap, "%.2f %.2f %.2f", a, b, c);
    else
        snprintf(out, cap, "unknown");
    if (f) fclose(f);
}

void bu_begin(const char *tag) {
    char load[64];
    bu__tag = tag;
    bu__t0 = bu_now();
    bu__loadavg(load, sizeof load);
    printf("# %s: compiler ", tag);
#if defined(__clang__)
    printf("clang %s", __clang_version__);
#elif defined(__GNUC__)
    printf("gcc %s", __VERSION__);
#else
    printf("unknown");
#endif
    printf("; clock %s; load average (1, 5, 15 min) at start %s\n",
           bu__cpu ? "thread CPU time" : "monotonic wall time", load);
    fflush(stdout);
}

void bu_end(void) {
    char load[64];
    bu__loadavg(load, sizeof load);
    printf("# %s: total %.0f s; load average at the end %s\n", bu__tag, bu_now() - bu__t0, load);
    fflush(stdout);
}

static int bu__cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

bu_stats bu_summary(const double *v, int n) {
    double w[BU__REPEATS_MAX];
    bu_stats s;
    int k;
    if (n > BU__REPEATS_MAX) n = BU__REPEATS_MAX;
    s.n = n;
    if (n < 1) {
        s.median = s.min = s.max = (double)NAN;
        return s;
    }
    for (k = 0; k < n; ++k) w[k] = v[k];
    qsort(w, (size_t)n, sizeof *w, bu__cmp);
    s.min = w[0];
    s.max = w[n - 1];
    s.median = n % 2 ? w[n / 2] : 0.5 * (w[n / 2 - 1] + w[n / 2]);
    return s;
}

bu_stats bu_time(bu_fn f, void *ctx, double seconds, int repeats) {
    double t[BU__REPEATS_MAX], el, per;
    long calls = 1, i;
    int r;
    if (repeats > BU__REPEATS_MAX) repeats = BU__REPEATS_MAX;
    if (repeats < 1) repeats = 1;
    f(ctx); /* warm-up: page faults, caches, branch predictors */
    for (;;) {
        double t0 = bu_clock();
        for (i = 0; i < calls; ++i) f(ctx);
        el = bu_clock() - t0;
        if (el >= 0.1 * seconds || calls >= (1L << 30)) break;
        calls *= 2;
    }
    per = el / (double)calls;
    calls = (long)ceil(seconds / (per > 1e-9 ? per : 1e-9));
    if (calls < 1) calls = 1;
    for (r = 0; r < repeats; ++r) {
        double t0 = bu_clock();
        for (i = 0; i < calls; ++i) f(ctx);
        t[r] = (bu_clock() - t0) / (double)calls;
    }
    return bu_summary(t, repeats);
}

/* ---- the yardstick ----------------------------------------------------------------- */

/* "16384K", "32M", "524288": bytes, 0 if unreadable */
static size_t bu__parse_size(const char *s) {
    char *end;
    double v = strtod(s, &end);
    if (!(v > 0)) return 0;
    if (*end == 'K' || *end == 'k') v *= 1024;
    else if (*end == 'M' || *end == 'm') v *= 1024.0 * 1024;
    else if (*end == 'G' || *end == 'g') v *= 1024.0 * 1024 * 1024;
    return (size_t)v;
}

static int bu__read_line(const char *path, char *out, size_t cap) {
    FILE *f = fopen(path, "r");
    int ok = f && fgets(out, (int)cap, f) != NULL;
    if (f) fclose(f);
    return ok;
}

/* The largest data or unified cache of cpu0 in /sys, at its highest level. */
static size_t bu__llc_sys(void) {
    size_t best = 0;
    int k, best_level = 0;
    for (k = 0; k < 16; ++k) {
        char path[128], line[64];
        int level;
        size_t bytes;
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/type", k);
        if (!bu__read_line(path, line, sizeof line)) continue;
        if (strncmp(line, "Instruction", 11) == 0) continue;
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/level", k);
        if (!bu__read_line(path, line, sizeof line)) continue;
        level = atoi(line);
        snprintf(path, sizeof path, "/sys/devices/system/cpu/cpu0/cache/index%d/size", k);
        if (!bu__read_line(path, line, sizeof line)) continue;
        bytes = bu__parse_size(line);
        if (bytes && (level > best_level || (level == best_level && bytes > best))) {
            best = bytes;
            best_level = level;
        }
    }
    return best;
}

static size_t bu__llc(const char **source) {
    size_t b = bu__llc_sys();
    long v = -1;
    if (b) {
        *source = "/sys/devices/system/cpu/cpu0/cache";
        return b;
    }
#ifdef _SC_LEVEL3_CACHE_SIZE
    v = sysconf(_SC_LEVEL3_CACHE_SIZE);
    if (v > 0) {
        *source = "sysconf(_SC_LEVEL3_CACHE_SIZE)";
        return (size_t)v;
    }
#endif
#ifdef _SC_LEVEL2_CACHE_SIZE
    v = sysconf(_SC_LEVEL2_CACHE_SIZE);
    if (v > 0) {
        *source = "sysconf(_SC_LEVEL2_CACHE_SIZE)";
        return (size_t)v;
    }
#endif
    (void)v;
    *source = "assumed (neither /sys nor sysconf says)";
    return 32 * BU__MIB;
}

static volatile double bu__zero = 0.0;

static void bu__copy(double *restrict a, const double *restrict b, double z, size_t n) {
    size_t i;
    for (i = 0; i < n; ++i) a[i] = b[i] + z;
}

static void bu__triad(double *restrict a, const double *restrict b, const double *restrict c, double s,
                      size_t n) {
    size_t i;
    for (i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}

const bu_bandwidth *bu_yardstick(void) {
    bu_bandwidth *w = &bu__bw;
    size_t n, i, bytes;
    double *a, *b, *c, tc[BU__YARD_ROUNDS], tt[BU__YARD_ROUNDS], s = 3.0, err = 0;
    bu_stats sc, st;
    int r;
    if (bu__bw_done) return w;
    bu__bw_done = 1;
    memset(w, 0, sizeof *w);
    w->llc_bytes = bu__llc(&w->llc_source);
    bytes = 8 * w->llc_bytes;
    if (bytes < 64 * BU__MIB) bytes = 64 * BU__MIB;
    if (bytes > 512 * BU__MIB) bytes = 512 * BU__MIB;
    n = bytes / sizeof(double);
    w->array_bytes = n * sizeof(double);
    a = (double *)malloc(w->array_bytes);
    b = (double *)malloc(w->array_bytes);
    c = (double *)malloc(w->array_bytes);
    if (!a || !b || !c) {
        fprintf(stderr, "bench_util: out of memory for the bandwidth yardstick (3 x %zu MiB)\n",
                w->array_bytes / BU__MIB);
        free(a); free(b); free(c);
        return w;
    }
    for (i = 0; i < n; ++i) { a[i] = 0; b[i] = 1; c[i] = 2; } /* page faults out of the timing */
    bu__copy(a, b, bu__zero, n);
    bu__triad(a, b, c, s, n);
    for (r = 0; r < BU__YARD_ROUNDS; ++r) {
        double t0 = bu_clock();
        bu__copy(a, b, bu__zero, n);
        tc[r] = bu_clock() - t0;
        for (i = 0; i < n; i += 4099) err += a[i] - b[i];
        t0 = bu_clock();
        bu__triad(a, b, c, s, n);
        tt[r] = bu_clock() - t0;
    }
    for (i = 0; i < n; i += 4097) err += a[i] - (b[i] + s * c[i]);
    sc = bu_summary(tc, BU__YARD_ROUNDS);
    st = bu_summary(tt, BU__YARD_ROUNDS);
    w->copy_gbs = 16.0 * (double)n / sc.median * 1e-9;
    w->copy_min = 16.0 * (double)n / sc.max * 1e-9;
    w->copy_max = 16.0 * (double)n / sc.min * 1e-9;
    w->triad_gbs = 24.0 * (double)n / st.median * 1e-9;
    w->triad_min = 24.0 * (double)n / st.max * 1e-9;
    w->triad_max = 24.0 * (double)n / st.min * 1e-9;
    w->ok = err == 0;
    free(a); free(b); free(c);
    printf("# %s yardstick: last-level cache %zu KiB (%s); 3 arrays of %zu MiB; one thread; medians of %d "
           "rounds; copy %.1f GB/s (%.1f..%.1f), triad %.1f GB/s (%.1f..%.1f); counted 16 and 24 B per "
           "element (write-allocate not counted); roofline bandwidth = copy%s\n",
           bu__tag, w->llc_bytes / 1024, w->llc_source, w->array_bytes / BU__MIB, BU__YARD_ROUNDS, w->copy_gbs,
           w->copy_min, w->copy_max, w->triad_gbs, w->triad_min, w->triad_max, w->ok ? "" : " (CHECK FAILED)");
    bu_report(w->copy_gbs, "GB/s", BU_NO_ROOFLINE, "stream_copy_%s", bu__tag);
    bu_report(w->triad_gbs, "GB/s", BU_NO_ROOFLINE, "stream_triad_%s", bu__tag);
    return w;
}

double bu_roofline(double gbs) {
    const bu_bandwidth *w = bu_yardstick();
    return w->ok && w->copy_gbs > 0 ? 100 * gbs / w->copy_gbs : BU_NO_ROOFLINE;
}

/* The arrays' size of the one-thread yardstick, shared out among nt threads: thread t
   owns elements n t / nt .. n (t + 1) / nt - 1 of each array, first touches them and
   alone reads and writes them; every round's copy and triad start and end at barriers,
   and the master thread's wall clock times them. */
static bu_bandwidth bu__bwt[BU_THREADS_MAX + 1];
static int bu__bwt_done[BU_THREADS_MAX + 1];

const bu_bandwidth *bu_yardstick_threads(int nt) {
    static bu_bandwidth none;
    bu_bandwidth *w;
    if (nt < 1 || nt > BU_THREADS_MAX) return &none;
    w = &bu__bwt[nt];
    if (bu__bwt_done[nt]) return w;
    bu__bwt_done[nt] = 1;
    memset(w, 0, sizeof *w);
#if !defined(_OPENMP)
    return w;
#else
    size_t n, bytes;
    double *a, *b, *c, tc[BU__YARD_ROUNDS], tt[BU__YARD_ROUNDS], s = 3.0, err = 0;
    bu_stats sc, st;
    int team = 0;
    w->llc_bytes = bu__llc(&w->llc_source);
    bytes = 8 * w->llc_bytes;
    if (bytes < 64 * BU__MIB) bytes = 64 * BU__MIB;
    if (bytes > 512 * BU__MIB) bytes = 512 * BU__MIB;
    n = bytes / sizeof(double);
    w->array_bytes = n * sizeof(double);
    a = (double *)malloc(w->array_bytes);
    b = (double *)malloc(w->array_bytes);
    c = (double *)malloc(w->array_bytes);
    if (!a || !b || !c) {
        fprintf(stderr, "bench_util: out of memory for the %d-thread yardstick (3 x %zu MiB)\n", nt,
                w->array_bytes / BU__MIB);
        free(a); free(b); free(c);
        return w;
    }
#pragma omp parallel num_threads(nt) reduction(+ : err)
    {
        int t = omp_get_thread_num(), m = omp_get_num_threads(), r;
        size_t lo = (size_t)((double)n * t / m), hi = (size_t)((double)n * (t + 1) / m), i;
        double t0 = 0;
#pragma omp single
        team = m;
        for (i = lo; i < hi; ++i) { a[i] = 0; b[i] = 1; c[i] = 2; } /* first touch by the owner */
        bu__copy(a + lo, b + lo, bu__zero, hi - lo);
        bu__triad(a + lo, b + lo, c + lo, s, hi - lo);
        for (r = 0; r < BU__YARD_ROUNDS; ++r) {
#pragma omp barrier
#pragma omp master
            t0 = bu_now();
            bu__copy(a + lo, b + lo, bu__zero, hi - lo);
#pragma omp barrier
#pragma omp master
            {
                tc[r] = bu_now() - t0;
                t0 = bu_now();
            }
            for (i = lo; i < hi; i += 4099) err += a[i] - b[i];
            bu__triad(a + lo, b + lo, c + lo, s, hi - lo);
#pragma omp barrier
#pragma omp master
            tt[r] = bu_now() - t0;
        }
        for (i = lo; i < hi; i += 4097) err += a[i] - (b[i] + s * c[i]);
    }
    sc = bu_summary(tc, BU__YARD_ROUNDS);
    st = bu_summary(tt, BU__YARD_ROUNDS);
    w->copy_gbs = 16.0 * (double)n / sc.median * 1e-9;
    w->copy_min = 16.0 * (double)n / sc.max * 1e-9;
    w->copy_max = 16.0 * (double)n / sc.min * 1e-9;
    w->triad_gbs = 24.0 * (double)n / st.median * 1e-9;
    w->triad_min = 24.0 * (double)n / st.max * 1e-9;
    w->triad_max = 24.0 * (double)n / st.min * 1e-9;
    w->ok = err == 0 && team == nt;
    free(a); free(b); free(c);
    printf("# %s yardstick on %d threads (%d ran): 3 arrays of %zu MiB, each thread its own share; wall clock; "
           "medians of %d rounds; copy %.1f GB/s (%.1f..%.1f), triad %.1f GB/s (%.1f..%.1f)%s\n",
           bu__tag, nt, team, w->array_bytes / BU__MIB, BU__YARD_ROUNDS, w->copy_gbs, w->copy_min, w->copy_max,
           w->triad_gbs, w->triad_min, w->triad_max, w->ok ? "" : " (CHECK FAILED or fewer threads)");
    bu_report(w->copy_gbs, "GB/s", BU_NO_ROOFLINE, "stream_copy_threads%d_%s", nt, bu__tag);
    bu_report(w->triad_gbs, "GB/s", BU_NO_ROOFLINE, "stream_triad_threads%d_%s", nt, bu__tag);
    return w;
#endif
}

double bu_roofline_threads(double gbs, int nt) {
    const bu_bandwidth *w = bu_yardstick_threads(nt);
    return w->ok && w->copy_gbs > 0 ? 100 * gbs / w->copy_gbs : BU_NO_ROOFLINE;
}

/* ---- lines ------------------------------------------------------------------------- */

static void bu__format(char *out, size_t cap, double v) {
    if (fabs(v) >= 1e4 && fabs(v) < 1e15) snprintf(out, cap, "%.0f", v);
    else snprintf(out, cap, "%.4g", v);
}

/* the CSV named by BENCH_CSV: one row, the header first if the file is empty */
static void bu__csv(const char *name, const char *value, const char *unit, double pct) {
    static int warned;
    const char *path = getenv("BENCH_CSV");
    FILE *f;
    if (!path || !*path) return;
    if (!(f = fopen(path, "a"))) {
        if (!warned) fprintf(stderr, "bench_util: cannot append to BENCH_CSV=%s\n", path);
        warned = 1;
        return;
    }
    if (fseek(f, 0, SEEK_END) == 0 && ftell(f) == 0) fprintf(f, "name,value,unit,roofline_pct\n");
    if (pct >= 0) fprintf(f, "%s,%s,%s,%.0f\n", name, value, unit, pct);
    else fprintf(f, "%s,%s,%s,\n", name, value, unit);
    fclose(f);
}

void bu_report(double value, const char *unit, double roofline_pct, const char *name_fmt, ...) {
    char name[160], num[64];
    const char *p;
    va_list ap;
    va_start(ap, name_fmt);
    vsnprintf(name, sizeof name, name_fmt, ap);
    va_end(ap);
    for (p = name; *p; ++p)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || *p == '_')) {
            fprintf(stderr, "bench_util: the name \"%s\" is not [A-Za-z0-9_]\n", name);
            break;
        }
    if (!*unit || strpbrk(unit, " ,\t\n")) fprintf(stderr, "bench_util: the unit \"%s\" is empty or has a space or comma\n", unit);
    bu__format(num, sizeof num, value);
    if (roofline_pct >= 0) printf("bench: %s %s %s roofline=%.0f%%\n", name, num, unit, roofline_pct);
    else printf("bench: %s %s %s\n", name, num, unit);
    fflush(stdout);
    bu__csv(name, num, unit, roofline_pct);
}

#endif /* BENCH_UTIL_IMPLEMENTED */
#endif /* BENCH_UTIL_IMPLEMENTATION */
