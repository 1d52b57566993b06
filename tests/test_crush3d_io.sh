#!/bin/sh
# tests/test_crush3d_io.sh BUILD - examples/crush3d's core from a geometry
# file (--geometry) and its stop and resume (--checkpoint-every, --stop-at,
# --restart), on a small core (about 200 spheres, 1 s, bonds breaking):
#   the round trip: --write-geometry, then --geometry of that file, gives
#   every output file of the built core's run byte for byte;
#   a GenGeo packing (python3-gengeo: a cylinder of radius 4 m and height 16 m
#   by InsertGenerator3D in an MNTable3D, bonds by generateBonds, written by
#   MNTable3D.write) runs: its spheres and bonds counted as the file lists
#   them, the first VTK frame's centres and radii those of the file (parsed
#   here), its bond cells the file's pairs in the file's order, the first
#   CSV row's platen gap the file's max(z + r) - min(z - r), the held amount
#   at t = 0 the volume of the outline (the regular polygon of
#   ceil(2 pi R / (0.5 r_mean)) sides, at least 16, about the middle of the
#   extents, circumscribing R = max(rho + r), times the gap: the Laguerre
#   cells tile it, c = 1), held + released = initial at every row, bonds
#   breaking; the same file without its bonds gets one per Laguerre face; a
#   GenGeo box (BoxWithPlanes3D, 7 x 7 x 14 m) runs with a rectangular
#   section, its held amount at t = 0 the volume of its extents;
#   refusals, exit code 2 and one sentence naming the file and the reason: a
#   2D file, a NaN radius, a missing file, fewer than 50 spheres, a ball (not
#   a core: one sphere at each end), an L-shaped section (the cylinder less a
#   quadrant), a bond between spheres that are not neighbours, a malformed
#   '# axis' line;
#   stop and resume: a run writing checkpoints, a run stopped by --stop-at and
#   resumed, one stopped by SIGINT (status 130) and resumed, a run resumed from a checkpoint older than its outputs, and a
#   file core stopped and resumed give every output file of the run that
#   never stopped, byte for byte; a resume is refused (exit code 1, the reason
#   on stderr, the CSV left as it was) with other options, a truncated
#   checkpoint, a flipped byte, another program's checkpoint and a damaged
#   DEM state (both with a valid CRC-32, zlib's), a changed CSV and a geometry
#   file changed since the stop.
# Last line "N passed, N failed"; exits non-zero on a failure.
b=${1:-build}
to=${TEST_TIMEOUT:-120}
. "$(dirname "$0")/examples_lib.sh"
S="--n 200 --t-end 1 --csv-every 0.05 --vtk-every 0.25"
py=/usr/bin/python3

# run OUT ARGS...: crush3d ARGS --out OUT, stdout, stderr to $tmp/out, $tmp/err; the exit
# code in $rc (in place of examples_lib.sh's run)
run() {
    o=$1; shift
    timeout "$to" "$b/crush3d" "$@" --out "$o" >"$tmp/out" 2>"$tmp/err"
    rc=$?
}
# refused NAME RC NEEDLE ARGS...: exit code RC, stderr holds NEEDLE
refused() {
    name=$1; want=$2; needle=$3; shift 3
    run "$tmp/r" "$@"
    if [ "$rc" -ne "$want" ]; then fail "$name" "exit code $rc, expected $want"
    elif ! grep -qF -- "$needle" "$tmp/err"; then fail "$name" "stderr does not hold '$needle'"
    else pass "$name"; fi
}

# ---- the round trip ---------------------------------------------------------------------
run "$tmp/a" $S
if [ "$rc" -eq 0 ]; then pass "the built core runs"; else fail "the built core" "exit code $rc"; fi
cp "$tmp/out" "$tmp/a.out"
run "$tmp/w" $S --write-geometry "$tmp/core.txt"
np=$(sed -n 's/^crush3d: \([0-9]*\) spheres (of.*/\1/p' "$tmp/a.out")
nb=$(sed -n 's/^crush3d: [0-9]* spheres (of [^)]*), \([0-9]*\) bonds.*/\1/p' "$tmp/a.out")
if [ "$rc" -eq 0 ] && grep -qx "particles $np" "$tmp/core.txt" && grep -qx "bonds $nb" "$tmp/core.txt" &&
   grep -qx "dimension 3" "$tmp/core.txt" && [ ! -e "$tmp/w/crush3d_gas.csv" ]; then
    pass "--write-geometry writes the core ($np spheres, $nb bonds) and exits"
else
    fail "--write-geometry" "exit code $rc, spheres '$np', bonds '$nb'"
fi
run "$tmp/g" $S --geometry "$tmp/core.txt"
if [ "$rc" -eq 0 ] && grep -qF "$np spheres from $tmp/core.txt (coaldiff format" "$tmp/out" &&
   grep -qF "$nb bonds (the file's" "$tmp/out" && grep -qF "from its '# axis' line" "$tmp/out"; then
    pass "--geometry of the written core runs ($np spheres, the file's $nb bonds, its axis)"
else
    fail "--geometry of the written core" "exit code $rc: $(head -n 1 "$tmp/out")"
fi
same "the round trip: every output file as the built core's, byte for byte" "$tmp/a" "$tmp/g"

# ---- a GenGeo packing -------------------------------------------------------------------
if $py -c 'import gengeo' 2>/dev/null; then
    $py - "$tmp" >"$tmp/gg.out" 2>&1 <<'EOF'
import sys
from gengeo import *
R, H = 4.0, 16.0
vol = CylinderVol(Vector3(0.0, 0.0, 0.0), Vector3(0.0, 0.0, 1.0), H, R)
t = MNTable3D(Vector3(-R, -R, 0.0), Vector3(R, R, H), 2.5, 1)
InsertGenerator3D(0.5, 1.0, 1000, 1000, 1e-6, False).generatePacking(vol, t, 0, 1)
t.generateBonds(0, 1e-5, 0)
t.write(sys.argv[1] + '/gg.geo', 1)
# the same spheres without bonds
L = open(sys.argv[1] + '/gg.geo').read().split('\n')
k = L.index('BeginConnect')
open(sys.argv[1] + '/gg_nobonds.geo', 'w').write('\n'.join(L[:k + 1] + ['0', 'EndConnect', '']))
# the spheres outside the quadrant x > 0, y > 0: an L-shaped section (coaldiff's format, no bonds)
s = L.index('Simple'); P = [l.split() for l in L[s + 2:s + 2 + int(L[s + 1])]]
P = [p for p in P if not (float(p[0]) > 0 and float(p[1]) > 0)]
open(sys.argv[1] + '/quarter.txt', 'w').write('coaldiff-geometry 1\ndimension 3\nparticles %d\n%sbonds 0\n' % (
    len(P), ''.join('%s %s %s %s\n' % tuple(p[:4]) for p in P)))
# a box 7 x 7 x 14 m (BoxWithPlanes3D), bonds by generateBonds
lo, hi = Vector3(0, 0, 0), Vector3(7, 7, 14)
box = BoxWithPlanes3D(lo, hi)
for p, n in ((lo, Vector3(1, 0, 0)), (lo, Vector3(0, 1, 0)), (lo, Vector3(0, 0, 1)),
             (hi, Vector3(-1, 0, 0)), (hi, Vector3(0, -1, 0)), (hi, Vector3(0, 0, -1))):
    box.addPlane(Plane(p, n))
t = MNTable3D(lo, hi, 2.5, 1)
InsertGenerator3D(0.5, 1.0, 1000, 1000, 1e-6, True).generatePacking(box, t, 0, 1)
t.generateBonds(0, 1e-5, 0)
t.write(sys.argv[1] + '/box.geo', 1)
EOF
    run "$tmp/gg" --t-end 1 --csv-every 0.05 --vtk-every 0.25 --geometry "$tmp/gg.geo"
    cp "$tmp/out" "$tmp/gg.run"
    if [ "$rc" -eq 0 ]; then pass "a GenGeo core (MNTable3D cylinder) runs"; else fail "the GenGeo core" "exit code $rc"; fi
    py_checks <<'EOF'
import csv, math, os
L = [l.split() for l in open(os.path.join(tmp, 'gg.geo'))]
k = next(i for i, l in enumerate(L) if l == ['Simple'])
n = int(L[k + 1][0]); P = [list(map(float, l[:4])) + [int(l[4])] for l in L[k + 2:k + 2 + n]]
c = next(i for i, l in enumerate(L) if l == ['BeginConnect'])
m = int(L[c + 1][0]); idx = {p[4]: i for i, p in enumerate(P)}
B = [(idx[int(l[0])], idx[int(l[1])]) for l in L[c + 2:c + 2 + m]]
out = open(os.path.join(tmp, 'gg.run')).read()
check(('crush3d: %d spheres from' % n) in out and ('%d bonds (the file\'s' % m) in out and 'GenGeo format' in out,
      'the GenGeo core: %d spheres, %d bonds, as the file lists them' % (n, m))
rows = [{q: float(v) for q, v in r.items()} for r in csv.DictReader(open(os.path.join(tmp, 'gg', 'crush3d_gas.csv')))]
lo = min(p[2] - p[3] for p in P); hi = max(p[2] + p[3] for p in P)
check(abs(rows[0]['platen_gap'] - (hi - lo)) <= 1e-9 * (hi - lo),
      'the platens on the extreme spheres: gap %.12g, the file\'s %.12g' % (rows[0]['platen_gap'], hi - lo))
cx = 0.5 * (min(p[0] - p[3] for p in P) + max(p[0] + p[3] for p in P))
cy = 0.5 * (min(p[1] - p[3] for p in P) + max(p[1] + p[3] for p in P))
Rc = max(math.hypot(p[0] - cx, p[1] - cy) + p[3] for p in P)
rm = sum(p[3] for p in P) / n
sides = max(16, math.ceil(2 * math.pi * Rc / (0.5 * rm)))
# the polygon of the tangents at angles 2 pi k / sides, clipped by the square cx +- Rc, cy +- Rc
def clip(poly, a, b, c): # keep a x + b y <= c
    res = []
    for i in range(len(poly)):
        p, q = poly[i], poly[(i + 1) % len(poly)]
        fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
        if fp <= 0: res.append(p)
        if fp * fq < 0:
            s = fp / (fp - fq); res.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return res
poly = [(cx - Rc, cy - Rc), (cx + Rc, cy - Rc), (cx + Rc, cy + Rc), (cx - Rc, cy + Rc)]
for k in range(sides):
    nx, ny = math.cos(2 * math.pi * k / sides), math.sin(2 * math.pi * k / sides)
    poly = clip(poly, nx, ny, Rc + nx * cx + ny * cy)
area = 0.5 * abs(sum(poly[i][0] * poly[(i + 1) % len(poly)][1] - poly[(i + 1) % len(poly)][0] * poly[i][1]
                     for i in range(len(poly))))
V = area * (hi - lo)
check(abs(rows[0]['held'] - V) <= 1e-9 * V, 'held at t = 0 %.12g = the outline\'s volume %.12g (%d sides, clipped by '
      'the square about the axis)' % (rows[0]['held'], V, sides))
h0 = rows[0]['held']
worst = max(abs(r['held'] + r['released'] - h0) / h0 for r in rows)
check(worst <= 1e-12 and rows[-1]['broken_bonds'] > 0 and abs(rows[-1]['t'] - 1) < 1e-9,
      'held + released = initial (worst %.2e), %d bonds broken by t = 1' % (worst, rows[-1]['broken_bonds']))
try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except Exception:
    vtk = None
    print('skip: /usr/bin/python3 cannot import vtk (Debian: python3-vtk9), the VTK read-back not run')
if vtk:
    def read(name):
        r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(os.path.join(tmp, 'gg', name)); r.Update()
        return r.GetOutput()
    p, l = read('crush3d_particles_0000.vtu'), read('crush3d_bonds_0000.vtu')
    X = vtk_to_numpy(p.GetPoints().GetData()); r = vtk_to_numpy(p.GetPointData().GetArray('radius'))
    check(len(X) == n and all(X[i][0] == P[i][0] and X[i][1] == P[i][1] and X[i][2] == P[i][2] and r[i] == P[i][3]
                              for i in range(n)), 'frame 0: the file\'s centres and radii, in file order')
    cells = vtk_to_numpy(l.GetCells().GetConnectivityArray()) if hasattr(l.GetCells(), 'GetConnectivityArray') else None
    if cells is not None:
        pairs = [(int(cells[2 * e]), int(cells[2 * e + 1])) for e in range(len(cells) // 2)]
        check(pairs == B, 'frame 0: the bond cells are the file\'s %d pairs, in its order' % m)
EOF
    run "$tmp/bx" --t-end 0.2 --csv-every 0.05 --vtk-every 0.1 --geometry "$tmp/box.geo"
    $py - "$tmp" >"$tmp/py.out" 2>&1 <<'EOF'
import csv, os, sys
tmp = sys.argv[1]
L = [l.split() for l in open(os.path.join(tmp, 'box.geo'))]
k = next(i for i, l in enumerate(L) if l == ['Simple'])
P = [list(map(float, l[:4])) for l in L[k + 2:k + 2 + int(L[k + 1][0])]]
c = next(i for i, l in enumerate(L) if l == ['BeginConnect'])
e = [min(p[d] - p[3] for p in P) for d in range(3)], [max(p[d] + p[3] for p in P) for d in range(3)]
V = (e[1][0] - e[0][0]) * (e[1][1] - e[0][1]) * (e[1][2] - e[0][2])
rows = list(csv.DictReader(open(os.path.join(tmp, 'bx', 'crush3d_gas.csv'))))
out = open(os.path.join(tmp, 'out')).read()
held = float(rows[0]['held'])
ok = ('%d spheres from' % len(P)) in out and ("%s bonds (the file's" % L[c + 1][0]) in out and 'rectangular section' in out
ok = ok and abs(held - V) <= 1e-9 * V
print('%s a GenGeo box (%d spheres, %s bonds): a rectangular section, held at t = 0 %.12g = the extents\' volume %.12g' % (
    'ok  ' if ok else 'FAIL', len(P), L[c + 1][0], held, V))
EOF
    if [ "$rc" -eq 0 ] && grep -q '^ok' "$tmp/py.out"; then pass "$(cut -c 6- "$tmp/py.out")"
    else fail "the GenGeo box" "exit code $rc: $(cat "$tmp/py.out")"; fi
    refused "refused: an L-shaped section" 2 "not a core: between 0.0 and 22.5 degrees about the axis" $S --geometry "$tmp/quarter.txt"
    run "$tmp/gn" --t-end 0.2 --csv-every 0.05 --vtk-every 0.1 --geometry "$tmp/gg_nobonds.geo"
    gb=$(sed -n 's/^crush3d: [0-9]* spheres from .* \([0-9][0-9]*\) bonds (one per Laguerre face.*/\1/p' "$tmp/out")
    fb=$(sed -n 's/^crush3d: [0-9]* spheres from .* \([0-9][0-9]*\) bonds (the file.*/\1/p' "$tmp/gg.run")
    if [ "$rc" -eq 0 ] && [ -n "$gb" ] && [ -n "$fb" ] && [ "$gb" -gt "$fb" ] && grep -qF "0 Laguerre faces without a bond" "$tmp/out"; then
        pass "the GenGeo spheres without bonds: one bond per Laguerre face ($gb, the file had $fb)"
    else
        fail "the GenGeo spheres without bonds" "exit code $rc, bonds '$gb' against '$fb'"
    fi
    cat > "$tmp/ball.py" <<'EOF'
import sys
from gengeo import *
t = MNTable3D(Vector3(-4, -4, -4), Vector3(4, 4, 4), 2.5, 1)
InsertGenerator3D(0.5, 1.0, 1000, 1000, 1e-6, False).generatePacking(SphereVol(Vector3(0.0, 0.0, 0.0), 4.0), t, 0, 1)
t.generateBonds(0, 1e-5, 0)
t.write(sys.argv[1], 1)
EOF
    $py "$tmp/ball.py" "$tmp/ball.geo" >/dev/null 2>&1
    refused "refused: a ball, not a core" 2 "not a core with flat ends: 1 sphere lies within 0.01 r_mean of the lowest bottom" \
        $S --geometry "$tmp/ball.geo"
else
    echo "skip: /usr/bin/python3 cannot import gengeo (Debian: python3-gengeo), the GenGeo checks not run"
fi

# ---- refused files ----------------------------------------------------------------------
awk 'NR == 9 { $4 = "nan" } 1' "$tmp/core.txt" >"$tmp/nan.txt"
refused "refused: a NaN radius" 2 "--geometry $tmp/nan.txt: line 9: radius must be a finite decimal number, got 'nan'" \
    $S --geometry "$tmp/nan.txt"
printf 'coaldiff-geometry 1\nparticles 2\n0 0 1\n2 0 1\nbonds 1\n0 1\n' >"$tmp/d2.txt"
refused "refused: a 2D file" 2 "a 2D geometry (2 disks); crush3d builds a 3D core" $S --geometry "$tmp/d2.txt"
refused "refused: a missing file" 2 "--geometry $tmp/none.txt: cannot read it" $S --geometry "$tmp/none.txt"
awk '/^particles/ { print "particles 40"; k = 40; next } k > 0 { print; k--; next } /^bonds/ { print "bonds 0"; exit } k == 0 && !/^[-0-9]/' \
    "$tmp/core.txt" >"$tmp/few.txt"
refused "refused: 40 spheres" 2 "40 spheres; a core needs at least 50" $S --geometry "$tmp/few.txt"
awk -v n="$np" '/^bonds/ { print; getline; print "0 " (n - 1); next } 1' "$tmp/core.txt" >"$tmp/far.txt"
refused "refused: a bond between spheres that are not neighbours" 2 "whose Laguerre cells share no face" $S --geometry "$tmp/far.txt"
sed 's/^# axis .*/# axis 1 abc/' "$tmp/core.txt" >"$tmp/axis.txt"
refused "refused: a malformed axis line" 2 "its '# axis' line does not give two finite numbers" $S --geometry "$tmp/axis.txt"
if [ ! -e "$tmp/r/crush3d_gas.csv" ]; then pass "the refused files wrote no output"; else fail "the refused files" "a CSV"; fi

# ---- stop and resume --------------------------------------------------------------------
run "$tmp/c" $S --checkpoint-every 0.3
if [ "$rc" -eq 0 ] && [ -s "$tmp/c/crush3d.ckpt" ] && grep -qF "checkpoint at t = 0.9" "$tmp/err"; then
    pass "a run writing checkpoints every 0.3 s exits 0"
else
    fail "a run writing checkpoints" "exit code $rc"
fi
same "a run writing checkpoints: every output as the run without" "$tmp/a" "$tmp/c"
run "$tmp/c" $S --restart "$tmp/c/crush3d.ckpt"
same "resumed from a checkpoint older than the outputs (t = 0.9): every output as the run that never stopped" "$tmp/a" "$tmp/c"
run "$tmp/d" $S --stop-at 0.4
rows=$(wc -l <"$tmp/d/crush3d_gas.csv")
if [ "$rc" -eq 0 ] && grep -qF "stopped at t = 0.4" "$tmp/err" && [ "$rows" -lt 12 ] && [ ! -e "$tmp/d/crush3d.pvd" ]; then
    pass "--stop-at 0.4 stops there ($rows CSV lines, no figures)"
else
    fail "--stop-at 0.4" "exit code $rc, $rows CSV lines"
fi
cp "$tmp/d/crush3d.ckpt" "$tmp/good.ckpt"
cp "$tmp/d/crush3d_gas.csv" "$tmp/stop.csv"
cp -r "$tmp/d" "$tmp/d0"
size=$(wc -c <"$tmp/good.ckpt")

# refusals (on a copy of the stopped run's outputs)
rrun() { name=$1; needle=$2; shift 2; rm -rf "$tmp/r"; cp -r "$tmp/d0" "$tmp/r"; refused "$name" 1 "$needle" "$@"
    if ! cmp -s "$tmp/stop.csv" "$tmp/r/crush3d_gas.csv"; then fail "$name: the CSV left as it was" "changed"; fi; }
rrun "refused: other options" "was written with 'tensile = 20', this run has 'tensile = 21'" $S --tensile 21 --restart "$tmp/good.ckpt"
head -c $((size - 100)) "$tmp/good.ckpt" >"$tmp/t.ckpt"
rrun "refused: a truncated checkpoint" "truncated: $((size - 100)) bytes of the $size" $S --restart "$tmp/t.ckpt"
$py - "$tmp" <<'EOF'
import struct, sys, zlib
tmp = sys.argv[1]
b = bytearray(open(tmp + '/good.ckpt', 'rb').read())
f = bytearray(b); f[len(f) // 2] ^= 0x10
open(tmp + '/f.ckpt', 'wb').write(f)
def sealed(x):
    x[-8:-4] = struct.pack('<I', zlib.crc32(bytes(x[:-8])) & 0xffffffff)
    return x
p = bytearray(b); p[40:64] = b'crush'.ljust(24, b'\0')
open(tmp + '/p.ckpt', 'wb').write(sealed(p))
# the dem.state section: its tag (the first 4 bytes of its data) changed
off = 64
while off < len(b) - 8:
    name = bytes(b[off:off + 24]).rstrip(b'\0'); L = struct.unpack('<Q', b[off + 24:off + 32])[0]
    if name == b'dem.state': break
    off += 32 + (L + 7) // 8 * 8
s = bytearray(b); s[off + 32] ^= 0x01
open(tmp + '/s.ckpt', 'wb').write(sealed(s))
EOF
rrun "refused: a flipped byte" "corrupted: CRC-32" $S --restart "$tmp/f.ckpt"
rrun "refused: another program's checkpoint" "a checkpoint of crush, not of crush3d" $S --restart "$tmp/p.ckpt"
rrun "refused: a damaged DEM state (a valid CRC)" "the DEM state is refused" $S --restart "$tmp/s.ckpt"
rm -rf "$tmp/r"; cp -r "$tmp/d0" "$tmp/r"
sed -i '2s/^0,/0.0,/' "$tmp/r/crush3d_gas.csv"
refused "refused: a CSV that differs from the checkpoint's" 1 "does not begin with the" $S --restart "$tmp/good.ckpt"
run "$tmp/d" $S --restart "$tmp/good.ckpt"
if [ "$rc" -eq 0 ] && grep -qF "resumed from $tmp/good.ckpt at t = 0.4" "$tmp/err"; then pass "the stopped run resumes"
else fail "the stopped run resumes" "exit code $rc"; fi
same "stopped at t = 0.4 and resumed: every output as the run that never stopped" "$tmp/a" "$tmp/d"

# SIGINT once the second VTK frame is there: a checkpoint at the next step, status 130
"$b/crush3d" $S --out "$tmp/i" >"$tmp/out" 2>"$tmp/err" &
pid=$!
n=0
while [ "$n" -lt 2000 ] && [ ! -f "$tmp/i/crush3d_particles_0001.vtu" ]; do sleep 0.01; n=$((n + 1)); done
kill -INT "$pid" 2>/dev/null
wait "$pid"
rc=$?
if [ "$rc" -eq 0 ]; then
    echo "skip: the run ended before SIGINT reached it"
elif [ "$rc" -eq 130 ] && grep -qF "on signal SIGINT" "$tmp/err"; then
    run "$tmp/i" $S --restart "$tmp/i/crush3d.ckpt"
    same "stopped by SIGINT (status 130) and resumed: every output as the run that never stopped" "$tmp/a" "$tmp/i"
else
    fail "SIGINT" "exit code $rc"
fi

# a file's core, stopped and resumed; then resumed with the file changed
cp "$tmp/core.txt" "$tmp/core_e.txt"
run "$tmp/e" $S --geometry "$tmp/core_e.txt" --stop-at 0.5
cp "$tmp/e/crush3d.ckpt" "$tmp/e.ckpt"; cp -r "$tmp/e" "$tmp/e0"
run "$tmp/e" $S --geometry "$tmp/core_e.txt" --restart "$tmp/e.ckpt"
same "a file's core stopped at t = 0.5 and resumed: every output as the built core's" "$tmp/a" "$tmp/e"
echo "# a comment added" >>"$tmp/core_e.txt"
rm -rf "$tmp/r"; cp -r "$tmp/e0" "$tmp/r"
refused "refused: resumed with the geometry file changed" 1 "was written with 'geometry = $tmp/core_e.txt ($(($(wc -c <"$tmp/core_e.txt") - 18)) bytes" \
    $S --geometry "$tmp/core_e.txt" --restart "$tmp/e.ckpt"

help_lists "--help lists --geometry, --checkpoint-every, --stop-at, --restart" crush3d --geometry --restart \
    --checkpoint-every --stop-at
summary
