#!/bin/sh
# tests/test_restart.sh BUILD - issue 16's stop and resume in crush and
# crush_fluid (the programs in the build directory BUILD, default build), on
# short runs that break bonds: every output file of a run that wrote
# checkpoints, of a run stopped (--stop-at, SIGINT, SIGTERM) and resumed
# (--restart), and of a run resumed from a checkpoint older than its outputs
# (a crash after it) is byte for byte that of the run that never stopped; the
# checkpoint's CRC-32 is zlib's over the bytes before its trailer; a
# truncated file, a flipped byte, another format version, another
# precision, another library version, another program's file, other options
# and a changed CSV are refused with exit code 1 and the reason, leaving the
# outputs as they were. Last line: "N passed, N failed"; exits non-zero on a
# failure.
b=${1:-build}
to=${TEST_TIMEOUT:-120}
. "$(dirname "$0")/examples_lib.sh"

# run PROG OUT ARGS...: stdout and stderr to $tmp/out, $tmp/err; the exit code in $rc (in
# place of examples_lib.sh's run)
run() {
    prog=$1; out=$2; shift 2
    timeout "$to" "$b/$prog" "$@" --out "$out" >"$tmp/out" 2>"$tmp/err"
    rc=$?
}

# signalled PROG OUT FILE SIGNAL ARGS...: runs in the background, sends SIGNAL once
# FILE (a later VTK frame) is there: the run is under way; waits; the exit code in $rc
signalled() {
    prog=$1; out=$2; file=$3; sig=$4; shift 4
    "$b/$prog" "$@" --out "$out" >"$tmp/out" 2>"$tmp/err" &
    pid=$!
    n=0
    while [ "$n" -lt 2000 ]; do
        [ -f "$out/$file" ] && break
        sleep 0.01; n=$((n + 1))
    done
    kill "-$sig" "$pid" 2>/dev/null
    wait "$pid"
    rc=$?
}

# refused NAME PROG OUT NEEDLE ARGS...: exit code 1, stderr holds NEEDLE
refused() {
    name=$1; prog=$2; out=$3; needle=$4; shift 4
    run "$prog" "$out" "$@"
    if [ "$rc" -ne 1 ]; then fail "$name" "exit code $rc, expected 1"; return; fi
    if ! grep -qF -- "$needle" "$tmp/err"; then fail "$name" "stderr does not say '$needle'"; return; fi
    pass "$name"
}

# patch FILE OFFSET BYTE [crc]: one byte set (and the CRC-32 made valid again: a file of another build)
patch() {
    python3 - "$@" <<'EOF'
import sys, zlib
path, off, val = sys.argv[1], int(sys.argv[2]), int(sys.argv[3], 0)
d = bytearray(open(path, 'rb').read())
d[off] = val if val >= 0 else d[off] ^ 0x40
if len(sys.argv) > 4:
    d[-8:-4] = zlib.crc32(bytes(d[:-8])).to_bytes(4, 'little')
open(path, 'wb').write(bytes(d))
EOF
}

if ! command -v python3 >/dev/null 2>&1; then echo "# python3 missing: the patched files are skipped"; fi

# ---- crush -----------------------------------------------------------------------------
CR="--t-end 2 --speed 0.8 --csv-every 0.05 --vtk-every 0.25"
# shellcheck disable=SC2086
run crush "$tmp/c_ref" $CR
[ "$rc" -eq 0 ] && grep -q "bonds broken" "$tmp/out" && pass "crush: the reference run" || fail "crush: the reference run" "exit code $rc"

# shellcheck disable=SC2086
run crush "$tmp/c_every" $CR --checkpoint-every 0.5
if [ "$rc" -eq 0 ] && [ -s "$tmp/c_every/crush.ckpt" ] && grep -q "checkpoint at t = 1.5" "$tmp/err" &&
    ! grep -q "checkpoint at t = 2" "$tmp/err"; then pass "crush: --checkpoint-every 0.5 writes at 0.5, 1, 1.5"
else fail "crush: --checkpoint-every 0.5" "exit code $rc"; fi
same "crush: writing checkpoints leaves every output as it was" "$tmp/c_ref" "$tmp/c_every"
if command -v python3 >/dev/null 2>&1 && python3 - "$tmp/c_every/crush.ckpt" <<'EOF'
import sys, zlib
d = open(sys.argv[1], 'rb').read()
ok = d[:8] == b'\x89CDCKPT\n' and int.from_bytes(d[16:24], 'little') == len(d) and d[-4:] == b'END\n'
sys.exit(0 if ok and zlib.crc32(d[:-8]) == int.from_bytes(d[-8:-4], 'little') else 1)
EOF
then pass "crush: the checkpoint's trailer is zlib's CRC-32 of the bytes before it"
else fail "crush: the checkpoint's trailer" "not zlib's CRC-32 (or python3 missing)"; fi

# a checkpoint that cannot be written: named, the run goes on, its exit code is 1
# shellcheck disable=SC2086
run crush "$tmp/c_nockpt" $CR --checkpoint-every 1 --checkpoint-file "$tmp/no/such/dir/c.ckpt"
[ "$rc" -eq 1 ] && grep -q "cannot write $tmp/no/such/dir/c.ckpt" "$tmp/err" && pass "crush: an unwritable checkpoint is named, exit code 1" ||
    fail "crush: an unwritable checkpoint" "exit code $rc"
same "crush: the run went on past the unwritable checkpoint" "$tmp/c_ref" "$tmp/c_nockpt"

# a stopping checkpoint that cannot be written: exit code 1, said so, and no figures of a run
# that ended part way
# shellcheck disable=SC2086
run crush "$tmp/c_nostop" $CR --stop-at 1 --checkpoint-file "$tmp/no/such/dir/c.ckpt"
if [ "$rc" -eq 1 ] && grep -q "could not be written: the outputs end there" "$tmp/err" &&
    [ ! -f "$tmp/c_nostop/fig6_snapshots.png" ] && [ -f "$tmp/c_nostop/crush_gas.csv" ]; then
    pass "crush: an unwritable stopping checkpoint: exit code 1, no figures"
else fail "crush: an unwritable stopping checkpoint" "exit code $rc or figures written"; fi

# a crash after the checkpoint at 1.5: the outputs reach t = 2, the resumed run rewrites them from 1.5
cp -r "$tmp/c_every" "$tmp/c_crash"
# shellcheck disable=SC2086
run crush "$tmp/c_crash" $CR --restart "$tmp/c_crash/crush.ckpt"
[ "$rc" -eq 0 ] && grep -q "resumed from .* at t = 1.5" "$tmp/err" && pass "crush: resumed at 1.5 over later outputs" ||
    fail "crush: resumed at 1.5 over later outputs" "exit code $rc"
same "crush: resumed after a crash: every output identical" "$tmp/c_ref" "$tmp/c_crash"

# shellcheck disable=SC2086
run crush "$tmp/c_stop" $CR --stop-at 1
[ "$rc" -eq 0 ] && grep -q "stopped at t = 1; resume with --restart" "$tmp/err" && [ ! -f "$tmp/c_stop/fig6_snapshots.png" ] &&
    pass "crush: --stop-at 1 stops with status 0 and no figures" || fail "crush: --stop-at 1" "exit code $rc"
cp "$tmp/c_stop/crush.ckpt" "$tmp/good.ckpt"
cp "$tmp/c_stop/crush_gas.csv" "$tmp/stop.csv"
# shellcheck disable=SC2086
run crush "$tmp/c_stop" $CR --restart "$tmp/c_stop/crush.ckpt"
[ "$rc" -eq 0 ] && pass "crush: resumed from t = 1" || fail "crush: resumed from t = 1" "exit code $rc"
same "crush: stopped at 1 and resumed: every output identical" "$tmp/c_ref" "$tmp/c_stop"

# shellcheck disable=SC2086
signalled crush "$tmp/c_int" crush_particles_0001.vtu INT $CR
if [ "$rc" -eq 130 ] && grep -q "on signal SIGINT; resume with --restart" "$tmp/err" && [ -s "$tmp/c_int/crush.ckpt" ]; then
    pass "crush: SIGINT writes a checkpoint and stops with status 130"
else fail "crush: SIGINT" "exit code $rc"; fi
# shellcheck disable=SC2086
run crush "$tmp/c_int" $CR --restart "$tmp/c_int/crush.ckpt"
[ "$rc" -eq 0 ] && pass "crush: resumed after SIGINT" || fail "crush: resumed after SIGINT" "exit code $rc"
same "crush: stopped by SIGINT and resumed: every output identical" "$tmp/c_ref" "$tmp/c_int"

# ---- refusals (the checkpoint at t = 1; the outputs of the stopped run) --------------
mkdir "$tmp/r"
size=$(wc -c <"$tmp/good.ckpt")
cp "$tmp/stop.csv" "$tmp/r/crush_gas.csv"
head -c $((size - 100)) "$tmp/good.ckpt" >"$tmp/r/t.ckpt"
# shellcheck disable=SC2086
refused "refused: a truncated checkpoint" crush "$tmp/r" "truncated: $((size - 100)) bytes of the $size" $CR --restart "$tmp/r/t.ckpt"
if cmp -s "$tmp/stop.csv" "$tmp/r/crush_gas.csv"; then pass "refused: the outputs left as they were"
else fail "refused: the outputs left as they were" "crush_gas.csv changed"; fi
if command -v python3 >/dev/null 2>&1; then
    cp "$tmp/good.ckpt" "$tmp/r/f.ckpt"; patch "$tmp/r/f.ckpt" $((size / 2)) -1
    # shellcheck disable=SC2086
    refused "refused: a flipped byte" crush "$tmp/r" "corrupted: CRC-32" $CR --restart "$tmp/r/f.ckpt"
    cp "$tmp/good.ckpt" "$tmp/r/v.ckpt"; patch "$tmp/r/v.ckpt" 8 2
    # shellcheck disable=SC2086
    refused "refused: another format version" crush "$tmp/r" "checkpoint format version 2, this build reads version 1" $CR --restart "$tmp/r/v.ckpt"
    cp "$tmp/good.ckpt" "$tmp/r/p.ckpt"; patch "$tmp/r/p.ckpt" 25 4 crc
    # shellcheck disable=SC2086
    refused "refused: a float build's checkpoint" crush "$tmp/r" "cd_real has 4 bytes (float), this build's has 8 (double)" $CR --restart "$tmp/r/p.ckpt"
    cp "$tmp/good.ckpt" "$tmp/r/l.ckpt"; patch "$tmp/r/l.ckpt" 30 99 crc
    # shellcheck disable=SC2086
    refused "refused: another library version" crush "$tmp/r" "written by coaldiff 0.99" $CR --restart "$tmp/r/l.ckpt"
fi
# shellcheck disable=SC2086
refused "refused: other options" crush "$tmp/r" "was written with 't_end = 2', this run has 't_end = 3'" --t-end 3 --speed 0.8 --csv-every 0.05 --vtk-every 0.25 --restart "$tmp/good.ckpt"
printf 'x' >>"$tmp/r/crush_gas.csv"
# shellcheck disable=SC2086
run crush "$tmp/r" $CR --restart "$tmp/good.ckpt"
[ "$rc" -eq 0 ] && pass "a CSV longer than at the checkpoint is cut back" || fail "a longer CSV" "exit code $rc"
printf '9' | dd of="$tmp/r/crush_gas.csv" bs=1 seek=40 conv=notrunc 2>/dev/null
# shellcheck disable=SC2086
refused "refused: a CSV that differs from the checkpoint's" crush "$tmp/r" "does not begin with the" $CR --restart "$tmp/good.ckpt"
# shellcheck disable=SC2086
refused "refused: another program's checkpoint" crush_fluid "$tmp/r" "a checkpoint of crush, not of crush_fluid" $CR --restart "$tmp/good.ckpt"

# ---- crush_fluid ------------------------------------------------------------------------
CF="--t-end 0.6 --speed 0.8 --csv-every 0.05 --vtk-every 0.15 --cell 1 --margin 4"
# shellcheck disable=SC2086
run crush_fluid "$tmp/f_ref" $CF
[ "$rc" -eq 0 ] && pass "crush_fluid: the reference run" || fail "crush_fluid: the reference run" "exit code $rc"
# shellcheck disable=SC2086
run crush_fluid "$tmp/f_stop" $CF --stop-at 0.3 --checkpoint-every 0.2
[ "$rc" -eq 0 ] && grep -q "checkpoint at t = 0.2" "$tmp/err" && grep -q "stopped at t = 0.3" "$tmp/err" &&
    pass "crush_fluid: --stop-at 0.3 (after a checkpoint at 0.2)" || fail "crush_fluid: --stop-at 0.3" "exit code $rc"
# shellcheck disable=SC2086
run crush_fluid "$tmp/f_stop" $CF --restart "$tmp/f_stop/crush_fluid.ckpt" --checkpoint-every 0.2
[ "$rc" -eq 0 ] && grep -q "checkpoint at t = 0.4" "$tmp/err" && pass "crush_fluid: resumed from t = 0.3" ||
    fail "crush_fluid: resumed from t = 0.3" "exit code $rc"
same "crush_fluid: stopped and resumed: every output identical" "$tmp/f_ref" "$tmp/f_stop"
# shellcheck disable=SC2086
signalled crush_fluid "$tmp/f_term" crush_fluid_grid_0001.vti TERM $CF
if [ "$rc" -eq 143 ] && grep -q "on signal SIGTERM" "$tmp/err" && [ -s "$tmp/f_term/crush_fluid.ckpt" ]; then
    pass "crush_fluid: SIGTERM writes a checkpoint and stops with status 143"
else fail "crush_fluid: SIGTERM" "exit code $rc"; fi
# shellcheck disable=SC2086
run crush_fluid "$tmp/f_term" $CF --restart "$tmp/f_term/crush_fluid.ckpt"
[ "$rc" -eq 0 ] && pass "crush_fluid: resumed after SIGTERM" || fail "crush_fluid: resumed after SIGTERM" "exit code $rc"
same "crush_fluid: stopped by SIGTERM and resumed: every output identical" "$tmp/f_ref" "$tmp/f_term"
# the disks' boundary is part of the state: a PSM checkpoint does not resume as IBB, and an IBB
# run (links, owners and g.ibb_mass in the checkpoint) stops and resumes bit for bit
# shellcheck disable=SC2086
refused "refused: a PSM checkpoint resumed with --fluid-boundary ibb" crush_fluid "$tmp/f_term" \
    "was written with 'fluid_boundary = psm', this run has 'fluid_boundary = ibb'" $CF --fluid-boundary ibb \
    --restart "$tmp/f_term/crush_fluid.ckpt"
# shellcheck disable=SC2086
run crush_fluid "$tmp/i_ref" $CF --fluid-boundary ibb
[ "$rc" -eq 0 ] && pass "crush_fluid --fluid-boundary ibb: the reference run" || fail "ibb: the reference run" "exit code $rc"
# shellcheck disable=SC2086
run crush_fluid "$tmp/i_stop" $CF --fluid-boundary ibb --stop-at 0.3
[ "$rc" -eq 0 ] && grep -q "stopped at t = 0.3" "$tmp/err" && pass "ibb: --stop-at 0.3" || fail "ibb: --stop-at 0.3" "exit code $rc"
# shellcheck disable=SC2086
refused "refused: an IBB checkpoint resumed with the PSM" crush_fluid "$tmp/i_stop" \
    "was written with 'fluid_boundary = ibb', this run has 'fluid_boundary = psm'" $CF --restart "$tmp/i_stop/crush_fluid.ckpt"
# shellcheck disable=SC2086
run crush_fluid "$tmp/i_stop" $CF --fluid-boundary ibb --restart "$tmp/i_stop/crush_fluid.ckpt"
[ "$rc" -eq 0 ] && pass "ibb: resumed from t = 0.3" || fail "ibb: resumed from t = 0.3" "exit code $rc"
same "crush_fluid --fluid-boundary ibb: stopped and resumed: every output identical" "$tmp/i_ref" "$tmp/i_stop"

summary
