/* link_bench.h - what bench_links.c (double, main) and bench_links_float.c (float)
   share. The benchmark's body is link_bench_body.h, included once per translation
   unit with its own CD_REAL (coaldiff.h has an include guard, so double and float
   cannot live in one translation unit). */
#ifndef LINK_BENCH_H
#define LINK_BENCH_H

typedef struct lb_opts {
    double seconds;  /* per repeat of every timing */
    int repeats;     /* repeats of every timing; medians are reported */
    int big;         /* also the 1024 x 1024 packing (beyond the last-level cache) */
} lb_opts;

/* one per translation unit; 0 on success */
int run_links_double(const lb_opts *o);
int run_links_float(const lb_opts *o);

#endif /* LINK_BENCH_H */
