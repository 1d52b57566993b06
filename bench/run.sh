#!/bin/sh
# bench/run.sh - runs one benchmark program and prints only its "bench:" and
# "# " lines (POSIX sh); exits with the program's own status when it fails
# (a pipe into grep would lose it). make bench runs every program this way.
#   sh bench/run.sh PROGRAM [ARGS...]
# Each program appends its figures to $BENCH_CSV itself (bench/bench_util.h)
# when that is set.
set -eu
[ $# -gt 0 ] || { echo "usage: sh bench/run.sh PROGRAM [ARGS...]" >&2; exit 2; }
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-bench.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
{ "$@" || echo $? >"$out/status"; } | grep -E '^(bench:|# )' || true
if [ -s "$out/status" ]; then
    echo "bench/run.sh: $1 failed with status $(cat "$out/status")" >&2
    exit 1
fi
