/* bench_links_float.c - the float half of bench_links (see bench_links.c).
   coaldiff.h has an include guard, so the float kernel needs its own
   translation unit; it defines run_links_float() and nothing else extern. */
#define _POSIX_C_SOURCE 200809L
#define CD_REAL float
#define LB_RUN_NAME run_links_float
#define LB_TYPE_NAME "float"
#include "link_bench_body.h"
