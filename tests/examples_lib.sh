#!/bin/sh
# tests/examples_lib.sh - the helpers the example test scripts share (sourced by
# tests/test_examples.sh and tests/test_examples_cells.sh after they set b, the build
# directory): a scratch folder, a time limit per case (EXAMPLE_TIMEOUT seconds, default
# 60), the pass and fail counters, and one function per kind of case.
limit=${EXAMPLE_TIMEOUT:-60}
passed=0; failed=0
tmp=$(mktemp -d) || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
if command -v timeout >/dev/null 2>&1; then run_limited() { timeout "$limit" "$@"; }
else run_limited() { "$@"; }; fi

ok() { passed=$((passed + 1)); echo "  ok   $1"; }
bad() { failed=$((failed + 1)); echo "  FAIL $1: $2"; sed 's/^/       | /' "$tmp/err" | head -n 5; }

# run PROGRAM ARGS...: runs $b/PROGRAM with a fresh --out; rc in $rc, stderr in $tmp/err
run() {
  prog=$1; shift
  rm -rf "$tmp/out"; mkdir -p "$tmp/out"
  run_limited "$b/$prog" --out "$tmp/out" "$@" >"$tmp/stdout" 2>"$tmp/err"; rc=$?
}

# stderr_has TEXT...: every TEXT occurs in stderr (fixed strings)
stderr_has() {
  for t in "$@"; do grep -F -e "$t" "$tmp/err" >/dev/null || { missing=$t; return 1; }; done
  return 0
}

# refuse NAME PROGRAM 'TEXT ...' ARGS...: exit 2, one line on stderr naming each TEXT
refuse() {
  n=$1; p=$2; texts=$3; shift 3
  run "$p" "$@"
  if [ "$rc" = 124 ]; then bad "$n" "still running after ${limit} s"; return; fi
  if [ "$rc" != 2 ]; then bad "$n" "exit code $rc, expected 2"; return; fi
  if [ "$(wc -l <"$tmp/err")" != 1 ]; then bad "$n" "stderr has $(wc -l <"$tmp/err") lines, expected one sentence"; return; fi
  # shellcheck disable=SC2086
  set -- $texts
  if stderr_has "$@"; then ok "$n"; else bad "$n" "stderr does not name '$missing'"; fi
}

# exits NAME CODE PROGRAM ARGS...: exit code CODE
exits() {
  n=$1; code=$2; p=$3; shift 3
  run "$p" "$@"
  if [ "$rc" = "$code" ]; then ok "$n"; else bad "$n" "exit code $rc, expected $code"; fi
}

# fails NAME CODE 'TEXT ...' PROGRAM ARGS...: exit code CODE, stderr names each TEXT
fails() {
  n=$1; code=$2; texts=$3; p=$4; shift 4
  run "$p" "$@"
  if [ "$rc" != "$code" ]; then bad "$n" "exit code $rc, expected $code"; return; fi
  # shellcheck disable=SC2086
  set -- $texts
  if stderr_has "$@"; then ok "$n"; else bad "$n" "stderr does not name '$missing'"; fi
}

# full_file NAME PROGRAM FILE ARGS...: FILE in --out is /dev/full: non-zero exit, stderr names FILE
full_file() {
  n=$1; p=$2; f=$3; shift 3
  if [ ! -w /dev/full ]; then echo "  skip $n: no /dev/full"; return; fi
  rm -rf "$tmp/out"; mkdir -p "$tmp/out"; ln -s /dev/full "$tmp/out/$f"
  run_limited "$b/$p" --out "$tmp/out" "$@" >"$tmp/stdout" 2>"$tmp/err"; rc=$?
  if [ "$rc" = 0 ] || [ "$rc" = 124 ]; then bad "$n" "exit code $rc on a full $f"; return; fi
  if stderr_has "$f"; then ok "$n"; else bad "$n" "stderr does not name $f"; fi
}

# full_stdout NAME PROGRAM ARGS...: stdout is /dev/full: non-zero exit, stderr says so
full_stdout() {
  n=$1; p=$2; shift 2
  if [ ! -w /dev/full ]; then echo "  skip $n: no /dev/full"; return; fi
  rm -rf "$tmp/out"; mkdir -p "$tmp/out"
  if [ "$p" = minimal ]; then run_limited "$b/$p" >/dev/full 2>"$tmp/err"; rc=$? # it takes no options
  else run_limited "$b/$p" --out "$tmp/out" "$@" >/dev/full 2>"$tmp/err"; rc=$?; fi
  if [ "$rc" = 0 ] || [ "$rc" = 124 ]; then bad "$n" "exit code $rc with stdout full"; return; fi
  if stderr_has "standard output"; then ok "$n"; else bad "$n" "stderr does not name standard output"; fi
}

# help_ranges NAME PROGRAM: every numeric option of --help states its range
help_ranges() {
  n=$1; p=$2
  run_limited "$b/$p" --help >"$tmp/stdout" 2>"$tmp/err"; rc=$?
  if [ "$rc" != 0 ]; then bad "$n" "--help exit code $rc"; return; fi
  missing=$(awk '/^  --/ { if (num && !rng) print opt; opt = $1; num = /<int|<real/; rng = 0 }
                 /value/ { rng = 1 }
                 END { if (num && !rng) print opt }' "$tmp/stdout" | tr '\n' ' ')
  if [ -z "$missing" ]; then ok "$n"; else echo "$missing" >"$tmp/err"; bad "$n" "no range for: $missing"; fi
}
