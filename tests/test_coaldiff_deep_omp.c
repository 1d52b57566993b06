/* test_coaldiff_deep_omp.c - test_coaldiff_deep.c built with -fopenmp (Makefile): every
   case with 1 thread (deep passes) and 2 threads (one step per pass, split among the
   threads), each against cd_step one sub-step at a time. */
#include "test_coaldiff_deep.c"
