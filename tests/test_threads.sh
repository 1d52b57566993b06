#!/bin/sh
# tests/test_threads.sh BUILD - dem.h's OpenMP build (-fopenmp) against its
# serial build: tests/test_dem_mechanics.c's test_threads (a bonded 4865-disk
# sample crushed for 400 steps, bonds breaking, the list rebuilt) run by the
# serial program BUILD/test_dem_mechanics and by the same test built with
# -fopenmp into BUILD/test_dem_mechanics_omp on 1 and 2 threads; the digests
# of everything dem.h wrote must be the same in all three runs, and in the
# serial test built with -DDEM_NO_DISPATCH (BUILD/test_dem_mechanics_nd). Then
# coaldiff.h's steps: tests/coaldiff_digests.c built serially and with
# -fopenmp (every integrator and cd_advance, uniform and per link, with and
# without released_each); each case's digest must be the serial build's on 1
# and on 2 threads. The OpenMP part is skipped when ${CC:-cc} has no OpenMP. Last
# line: "N passed, N failed".
b=${1:-build}
cc=${CC:-cc}
passed=0
failed=0
pass() { passed=$((passed + 1)); echo "ok   $1"; }
fail() { failed=$((failed + 1)); echo "FAIL $1: $2"; }
serial=$("$b/test_dem_mechanics" threads | sed -n 's/.*digest \([0-9a-f]*\).*/\1/p')
# dem.h's bond pass in its AVX2 copy (taken where the processor has it) against the generic
# loops (DEM_NO_DISPATCH): the same digest (on a processor without AVX2 both run the generic loops)
if $cc -std=c99 -O2 -DDEM_NO_DISPATCH -I. tests/test_dem_mechanics.c -o "$b/test_dem_mechanics_nd" -lgsl -lgslcblas -lm 2>"$b/test_threads_cc.log"; then
    nd=$("$b/test_dem_mechanics_nd" threads | sed -n 's/.*digest \([0-9a-f]*\).*/\1/p')
    if [ -n "$serial" ] && [ "$serial" = "$nd" ]; then pass "dem.h DEM_NO_DISPATCH build = default build ($serial)"
    else fail "dem.h DEM_NO_DISPATCH build = default build" "'$nd' against '$serial'"; fi
else fail "test_dem_mechanics.c builds with DEM_NO_DISPATCH" "see $b/test_threads_cc.log"; fi
if ! $cc -std=c99 -O2 -fopenmp -I. tests/test_dem_mechanics.c -o "$b/test_dem_mechanics_omp" -lgsl -lgslcblas -lm 2>>"$b/test_threads_cc.log"; then
    echo "# $cc -fopenmp does not build test_dem_mechanics.c (see $b/test_threads_cc.log): skipped"
    echo "$passed passed, $failed failed"
    [ "$failed" -eq 0 ]
    exit
fi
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
# coaldiff.h: the serial build's digests against the OpenMP build's on 1 and 2 threads
if ! $cc -std=c99 -O2 -I. tests/coaldiff_digests.c -o "$b/coaldiff_digests" -lm 2>>"$b/test_threads_cc.log" ||
   ! $cc -std=c99 -O2 -fopenmp -I. tests/coaldiff_digests.c -o "$b/coaldiff_digests_omp" -lm 2>>"$b/test_threads_cc.log"; then
    fail "coaldiff_digests builds" "see $b/test_threads_cc.log"
else
    "$b/coaldiff_digests" >"$b/coaldiff_digests.txt"
    OMP_WAIT_POLICY=passive "$b/coaldiff_digests_omp" >"$b/coaldiff_digests_omp.txt"
    for f in coaldiff_digests coaldiff_digests_omp; do
        if tail -n 1 "$b/$f.txt" | grep -q ' 0 failed$'; then pass "$f: every step OK, every budget closes ($(tail -n 1 "$b/$f.txt"))"
        else fail "$f: every step OK, every budget closes" "$(grep -v '^digest' "$b/$f.txt" | tr '\n' ' ')"; fi
    done
    n=$(grep -c '^digest ' "$b/coaldiff_digests.txt")
    [ "$n" -eq 24 ] && pass "coaldiff_digests: 24 cases" || fail "coaldiff_digests: 24 cases" "$n"
    while read -r tag m pl ea th ser; do
        [ "$tag" = digest ] || continue
        t1=$(awk -v m="$m" -v p="$pl" -v e="$ea" '$1 == "digest" && $2 == m && $3 == p && $4 == e && $5 == 1 { print $6 }' "$b/coaldiff_digests_omp.txt")
        t2=$(awk -v m="$m" -v p="$pl" -v e="$ea" '$1 == "digest" && $2 == m && $3 == p && $4 == e && $5 == 2 { print $6 }' "$b/coaldiff_digests_omp.txt")
        what="coaldiff $m perlink $pl released_each $ea: serial = 1 thread = 2 threads"
        if [ -n "$ser" ] && [ "$ser" = "$t1" ] && [ "$t1" = "$t2" ]; then pass "$what ($ser)"
        else fail "$what" "serial '$ser', 1 thread '$t1', 2 threads '$t2'"; fi
    done <"$b/coaldiff_digests.txt"
fi
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
