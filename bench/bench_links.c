/* bench_links.c - the link kernel: explicit Euler steps of coaldiff.h
   (cd_step(&s, CD_EULER, dt_max)) through the public API, in double (this file) and
   float (bench_links_float.c), against the memory bandwidth measured in the same run
   (bench_util.h's yardstick: roofline = counted bytes / time / copy GB/s).

   THE SHEETS (dem_hex_build, radius 1; bottom and top rows CD_FIXED at 0.2 and 0.5,
   the rest CD_FREE at 0.6, dt = s.dt_max, the state carried on from step to step)
     _N2006     68 x 30, sealed sides: the paper's sample (its arrays fit in L2)
     _N204000   68 x 3000, periodic x: the sample of bench/peers/liggghts_sheet.sh
                (about the size of the last-level cache)
     (no suffix) 1024 x 1024, periodic x, 1,048,576 disks: beyond the last-level cache
     _N204000t  3000 x 68, periodic x: the same count in rows of 68 (band 135 against
                5999), so that a deep pass's wavefront fits L2; only with --only N204000t
   each with
     uniform    g NULL (g_all = D_p = 6), measure NULL (measure_all = 2 sqrt(3) r^2)
     perlink    a conductance per link (D_p x [0.5, 1.5)) and a measure per particle
                (the cell's area x [0.9, 1.1))
   LINES (NAME = link_euler_<uniform|perlink>_<double|float><sheet>; medians)
     bench: NAME         Glinks/s            links / seconds per step
     bench: NAME_psteps  Mparticle-steps/s   particles / seconds per step
     bench: NAME_bw      GB/s roofline=PCT%  counted bytes / seconds per step
     bench: NAME_bytes   B/link              counted bytes per link-update of the layout
   and the same state advanced by cd_advance over k = CD_EULER_DEPTH sub-steps of dt_max
   per call (one deep pass: k sub-steps per pass over memory, on one thread):
     bench: link_advance<k>_<uniform|perlink>_<double|float><sheet>_psteps  Mparticle-steps/s
     bench: ..._bw  GB/s roofline=PCT%,  ..._bytes  B/link (the one-step bytes / k)
   (k passes deep where the rings fit the Euler scratch: the 68 x 3000 and 1024 x 1024
   sheets; the 68 x 30 sheet's 2006 particles hold rings for 2, so there a call is two
   passes of 2 and its _bytes and _bw lines count half the bytes moved.)
   The counted bytes (link_bench_body.h, lbk_bytes): the layout is index pairs (int
   i[L], j[L]), each array once per pass that reads or writes it:
     uniform 8 R n + n + 8 L,  per link 9 R n + n + (8 + R) L   (R = sizeof(cd_real))
   The "# " lines give the time per step (median, fastest and slowest repeat), the
   working set against the last-level cache, and the budget's drift over the timed
   steps (held + released - rounding, relative).

   BUILD AND RUN (from the repository root; make bench does this)
     cc -std=c99 -O2 -I. bench/bench_links.c bench/bench_links_float.c -o bench_links -lm
     ./bench_links [--quick] [--small] [--double | --float] [--only SHEET] [--cpu-time]
       --quick: shorter repeats (0.05 s, 5 repeats instead of 0.25 s, 7)
       --small: without the 1024 x 1024 packing
       --only SHEET: that sheet alone (N2006, N204000, 1024x1024 or N204000t)
       --cpu-time: the calling thread's CPU time instead of the wall clock (leaves out
         the slices other jobs take on a shared core; for one thread only)
   Built with -fopenmp, coaldiff.h's steps use OMP_NUM_THREADS threads (the "# " line
   at the start says how many). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "link_bench.h"

/* the double kernel (coaldiff.h's default CD_REAL) */
#define LB_RUN_NAME run_links_double
#define LB_TYPE_NAME "double"
#include "link_bench_body.h"

int main(int argc, char **argv) {
    lb_opts o;
    int k, do_double = 1, do_float = 1;
    o.seconds = 0.25;
    o.repeats = 7;
    o.big = 1;
    o.only = NULL;
    for (k = 1; k < argc; ++k) {
        if (!strcmp(argv[k], "--quick")) { o.seconds = 0.05; o.repeats = 5; }
        else if (!strcmp(argv[k], "--small")) o.big = 0;
        else if (!strcmp(argv[k], "--double")) do_float = 0;
        else if (!strcmp(argv[k], "--float")) do_double = 0;
        else if (!strcmp(argv[k], "--only") && k + 1 < argc) o.only = argv[++k];
        else if (!strcmp(argv[k], "--cpu-time")) bu_set_cpu_clock(1);
        else {
            fprintf(stderr, "usage: %s [--quick] [--small] [--double | --float] [--only N2006|N204000|1024x1024|N204000t] [--cpu-time]\n", argv[0]);
            return 2;
        }
    }
    bu_begin("links");
    printf("# links: every figure the median of %d repeats of >= %.2f s\n", o.repeats, o.seconds);
#if defined(_OPENMP)
    printf("# links: OpenMP, %d threads\n", omp_get_max_threads());
#else
    printf("# links: without OpenMP (one thread)\n");
#endif
    if (!bu_yardstick()->ok) return 1;
    if (do_double && run_links_double(&o)) return 1;
    if (do_float && run_links_float(&o)) return 1;
    bu_end();
    return 0;
}
