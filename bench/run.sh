#!/bin/sh
# bench/run.sh - build and run the coaldiff benchmarks (POSIX sh; run from
# anywhere, it works from the repository root). Prints only "bench:" result
# lines and "# " comment lines; compiler errors, if any, go to stderr.
# About 80 s on a 2-core machine.
#   CC=clang CFLAGS="-O2" sh bench/run.sh [BINARY] [--quick] [--no-proto] [--double | --float]
# BINARY: an already built bench_links (as `make bench` passes); without it
# the benchmark is built with ${CC:-cc} -std=c99 ${CFLAGS:--O2} into a
# temporary directory.
set -eu
cd "$(dirname "$0")/.."
out=$(mktemp -d "${TMPDIR:-/tmp}/coaldiff-bench.XXXXXX")
trap 'rm -rf "$out"' EXIT INT TERM
if [ $# -gt 0 ] && [ -f "$1" ] && [ -x "$1" ]; then
    bin=$1
    shift
    echo "# binary: $bin"
else
    CC=${CC:-cc}
    CFLAGS=${CFLAGS:--O2}
    bin=$out/bench_links
    # CFLAGS is split into words on purpose
    if ! $CC -std=c99 $CFLAGS -o "$bin" bench/bench_links.c bench/bench_links_float.c -lm 2>"$out/cc.log"; then
        cat "$out/cc.log" >&2
        exit 1
    fi
    echo "# build: $CC -std=c99 $CFLAGS -o bench_links bench/bench_links.c bench/bench_links_float.c -lm"
fi
# keep the benchmark's exit status across the filter
{ "$bin" "$@" || echo $? >"$out/status"; } | grep -E '^(bench:|# )' || true
if [ -s "$out/status" ]; then
    echo "bench_links failed with status $(cat "$out/status")" >&2
    exit 1
fi
