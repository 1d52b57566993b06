/* test_coaldiff_deep_float.c - test_coaldiff_deep.c with CD_REAL float. */
#define CD_REAL float
#include "test_coaldiff_deep.c"
