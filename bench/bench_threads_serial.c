/* bench_threads_serial.c - the serial build of bench_threads.c's kernels: compiled
   without -fopenmp and linked into bench_threads (see bench_threads.h), so that the
   OpenMP build on 1 thread is timed against the serial build in the same run. */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "coaldiff.h"
#include "dem.h"
#include "lbm.h"
#include "bench_sample.h"
#include "bench_threads.h"

#if defined(_OPENMP)
#error "bench_threads_serial.c is the serial build: compile it without -fopenmp"
#endif

#define BENCH_THREADS_KERNELS_PREFIX bts_
#include "bench_threads_kernels.h"
