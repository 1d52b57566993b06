/* tradeoff_float.c - the float half of examples/tradeoff (see tradeoff.c).
   coaldiff.h has an include guard, so the float build of the scenes needs its
   own translation unit; it defines tradeoff_run_float() and nothing else
   extern. The concentrations, measures, conductances and steps are float; the
   budgets (released, rounding) stay double, and s.rounding counts the amount
   that rounding the concentrations to float created or lost. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CD_REAL float
#include "../coaldiff.h"
#include "../dem.h"
#include "support/progress.h"

#define TR_RUN_NAME tradeoff_run_float
#include "tradeoff_scene.h"
