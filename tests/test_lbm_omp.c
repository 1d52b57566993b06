/* test_lbm_omp.c - lbm.h built with -fopenmp: the scenes of tests/lbm_inplace.h and
   tests/lbm_inplace3d.h, one
   copy of each stepped with 1 thread, the other with 2, both against the two-grid
   step, bit for bit (so 1 and 2 threads give the same bits).
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -O2 -fopenmp -I. tests/test_lbm_omp.c -lm */
#include <float.h>
#include <stdlib.h>
#include <string.h>

#include "lbm.h"
#include "check.h"
#include "lbm_inplace.h"
#include "lbm_track.h"
#include "lbm_walk.h"
#include "lbm_inplace3d.h"

int main(void) {
#ifndef _OPENMP
    printf("test_lbm_omp: built without -fopenmp, the two copies share one thread\n");
#endif
    RUN(test_inplace);
    RUN(test_psm_update);
    RUN(test_psm_update_drift);
    RUN(test_psm_update_threshold);
    RUN(coupling_walk);
    RUN(coupling_add_list);
    RUN(coupling_keep);
    RUN(test_inplace3d);
    return check_summary();
}
