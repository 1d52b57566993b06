/* link_bench.h - what bench_links.c (double, main, STREAM) and
   bench_links_float.c (float) share. Nothing here depends on CD_REAL: the
   kernel itself is in link_bench_kernel.h, included once per translation unit
   with a different CD_REAL (coaldiff.h has an include guard, so double and
   float cannot live in one translation unit). */
#ifndef LINK_BENCH_H
#define LINK_BENCH_H

typedef struct lb_opts {
    int rows, cols;          /* the big periodic hexagonal packing (>= 10^6 particles) */
    int small_rows, small_cols; /* the in-cache packing of the same shape */
    double min_time;         /* seconds per repeat of the headline timings (>= 0.5) */
    double micro_time;       /* seconds per repeat of the micro-timings and prototypes */
    int repeats;             /* repeats of every timing (>= 5); medians are reported */
    double triad_gbs;        /* roofline bandwidth measured by STREAM triad, GB/s */
    int protos;              /* also time the prototype kernels of proto_kernel.h */
} lb_opts;

/* defined in bench_links.c */
double lb_now(void);                      /* clock_gettime(CLOCK_MONOTONIC), seconds */
double lb_median(double *v, int n);       /* sorts v */

/* one per translation unit; return 0 on success */
int run_links_double(const lb_opts *o);
int run_links_float(const lb_opts *o);

#endif /* LINK_BENCH_H */
