/* tradeoff_fluid_float.c - the float half of examples/tradeoff_fluid (see
   tradeoff_fluid.c). lbm.h has an include guard, so the float build of the
   flows needs its own translation unit; it defines tradeoff_fluid_run_float()
   and nothing else extern. The populations and the step are float (LBM_REAL);
   the analytic answers, the errors and lbm.h's budgets stay double. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LBM_REAL float
#include "../lbm.h"
#include "support/progress.h"

#define TF_RUN_NAME tradeoff_fluid_run_float
#include "tradeoff_fluid_scene.h"
