/* test_lbm_float.c - lbm.h built with LBM_REAL float: the in-place step against the
   two-grid step it replaced, bit for bit, on the scenes of tests/lbm_inplace.h.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -O2 -I. tests/test_lbm_float.c -lm */
#define LBM_REAL float
#include <float.h>
#include <stdlib.h>
#include <string.h>

#include "lbm.h"
#include "check.h"
#include "lbm_inplace.h"
#include "lbm_track.h"
#include "lbm_walk.h"

int main(void) {
    RUN(test_inplace);
    RUN(test_psm_update);
    RUN(test_psm_update_drift);
    RUN(test_psm_update_threshold);
    RUN(coupling_walk);
    RUN(coupling_add_list);
    RUN(coupling_keep);
    return check_summary();
}
