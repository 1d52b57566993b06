#!/bin/sh
# tests/test_threads.sh BUILD - dem.h's OpenMP build (-fopenmp) against its
# serial build: tests/test_dem_mechanics.c's test_threads (a bonded 4865-disk
# sample crushed for 400 steps, bonds breaking, the list rebuilt) run by the
# serial program BUILD/test_dem_mechanics and by the same test built with
# -fopenmp into BUILD/test_dem_mechanics_omp on 1 and 2 threads; the digests
# of everything dem.h wrote must be the same in all three runs. Skipped (0
# passed) when ${CC:-cc} has no OpenMP. Last line: "N passed, N failed".
b=${1:-build}
cc=${CC:-cc}
passed=0
failed=0
pass() { passed=$((passed + 1)); echo "ok   $1"; }
fail() { failed=$((failed + 1)); echo "FAIL $1: $2"; }
if ! $cc -std=c99 -O2 -fopenmp -I. tests/test_dem_mechanics.c -o "$b/test_dem_mechanics_omp" -lgsl -lgslcblas -lm 2>"$b/test_threads_cc.log"; then
    echo "# $cc -fopenmp does not build test_dem_mechanics.c (see $b/test_threads_cc.log): skipped"
    echo "0 passed, 0 failed"
    exit 0
fi
serial=$("$b/test_dem_mechanics" threads | sed -n 's/.*digest \([0-9a-f]*\).*/\1/p')
# passive waiting: spinning threads are slowed down many times when other jobs share the cores
omp=$(OMP_WAIT_POLICY=passive "$b/test_dem_mechanics_omp" threads)
one=$(echo "$omp" | sed -n 's/.*digests \([0-9a-f]*\) (1 thread) \([0-9a-f]*\) (2).*/\1/p')
two=$(echo "$omp" | sed -n 's/.*digests \([0-9a-f]*\) (1 thread) \([0-9a-f]*\) (2).*/\2/p')
echo "# digests: serial build $serial, OpenMP build on 1 thread $one, on 2 threads $two"
if [ -n "$serial" ] && [ -n "$one" ] && [ "$serial" = "$one" ]; then pass "OpenMP build on 1 thread = serial build"
else fail "OpenMP build on 1 thread = serial build" "'$one' against '$serial'"; fi
if [ -n "$one" ] && [ "$one" = "$two" ]; then pass "2 threads = 1 thread"
else fail "2 threads = 1 thread" "'$two' against '$one'"; fi
if echo "$omp" | grep -qE '^0 passed|[1-9][0-9]* failed$'; then fail "test_threads in the OpenMP build" "$(echo "$omp" | tail -n 1)"
else pass "test_threads in the OpenMP build ($(echo "$omp" | tail -n 1))"; fi
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
