#!/bin/sh
# tests/examples_lib.sh - the helpers the example test scripts share (sourced by
# tests/test_examples*.sh, test_config.sh, test_geometry_examples.sh, test_restart.sh and
# test_crush3d*.sh after they set b, the build directory): a scratch folder, a time limit
# per case (EXAMPLE_TIMEOUT seconds, default 60), the pass and fail counters, one function
# per kind of case, and (at the end) the cases of the scripts that run a scene and check
# its outputs, under their own limit $to.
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

# ---- the scene scripts: a case's line "ok   NAME" or "FAIL NAME: WHY"; runs under $to seconds

# pass NAME; fail NAME WHY (then the last lines of $tmp/err, when there is one, without
# the progress lines)
pass() { passed=$((passed + 1)); echo "ok   $1"; }
fail() {
    failed=$((failed + 1)); echo "FAIL $1: $2"
    [ -s "$tmp/err" ] && grep -v '%' "$tmp/err" | sed 's/^/     | /' | tail -n 5
}

# runs_ok NAME DIR PROGRAM ARGS...: $b/PROGRAM ARGS --out DIR exits 0 (stdout DIR.out,
# stderr DIR.err)
runs_ok() {
    n=$1; d=$2; p=$3; shift 3
    if timeout "$to" "$b/$p" "$@" --out "$d" >"$d.out" 2>"$d.err"; then pass "$n exits 0"
    else fail "$n" "exit code $?"; tail -n 5 "$d.err"; fi
}

# header_is FILE ROW: the first line of the CSV FILE is ROW
header_is() {
    if [ "$(head -n 1 "$1")" = "$2" ]; then pass "csv header row"; else fail "csv header row" "$(head -n 1 "$1")"; fi
}

# py_checks: the python checks on stdin, after a prelude that sets tmp (this scratch
# folder) and defines check(cond, what) (a line "ok   what" or "FAIL what", counted), run
# by /usr/bin/python3; their lines printed and their counts added to passed and failed
py_checks() {
    {
        printf '%s\n' 'import sys' 'tmp = sys.argv[1]' 'passed = failed = 0' 'def check(cond, what):' \
            '    global passed, failed' '    if cond: passed += 1; print("ok   " + what)' \
            '    else: failed += 1; print("FAIL " + what)'
        cat
        echo "print('PY %d %d' % (passed, failed))"
    } >"$tmp/checks.py"
    /usr/bin/python3 "$tmp/checks.py" "$tmp" >"$tmp/py.out" 2>&1
    grep -v '^PY ' "$tmp/py.out"
    res=$(grep '^PY ' "$tmp/py.out")
    if [ -n "$res" ]; then
        # shellcheck disable=SC2086
        set -- $res
        passed=$((passed + $2)); failed=$((failed + $3))
    else
        fail "the python checks" "no summary: $(tail -n 3 "$tmp/py.out")"
    fi
}

# refused_run NAME PROGRAM "ARGS" NEEDLE FILE: exit code 2, stderr names NEEDLE, FILE not
# written in --out
refused_run() {
    rm -rf "$tmp/r"
    # shellcheck disable=SC2086
    timeout "$to" "$b/$2" $3 --out "$tmp/r" >"$tmp/r.out" 2>"$tmp/r.err"
    rc=$?
    if [ "$rc" -ne 2 ]; then fail "$1" "exit code $rc, expected 2"; return; fi
    if ! grep -qF -- "$4" "$tmp/r.err"; then fail "$1" "stderr does not name '$4': $(cat "$tmp/r.err")"; return; fi
    if [ -e "$tmp/r/$5" ]; then fail "$1" "wrote $5"; return; fi
    pass "$1"
}

# same NAME REF DIR: every file of REF in DIR, identical, and nothing more but checkpoints
same() {
    if out=$(diff -r -x '*.ckpt' "$2" "$3" 2>&1); then pass "$1"
    else fail "$1" "$(echo "$out" | head -n 3 | tr '\n' ' ')"; fi
}

# help_lists NAME PROGRAM OPTION...: --help exits 0 and names every OPTION
help_lists() {
    n=$1; p=$2; shift 2
    if "$b/$p" --help >"$tmp/h.out" 2>&1; then
        for o in "$@"; do grep -qF -- "$o" "$tmp/h.out" || { fail "--help" "no $o"; return; }; done
        pass "$n"
    else
        fail "--help" "$(head -n 3 "$tmp/h.out")"
    fi
}

# summary: the last line, "N passed, N failed"; its status non-zero on a failure
summary() {
    echo "$passed passed, $failed failed"
    [ "$failed" -eq 0 ]
}
