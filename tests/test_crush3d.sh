#!/bin/sh
# tests/test_crush3d.sh BUILD - examples/crush3d on a small core (about 400
# spheres), crushed, and the same core with the platens still:
#   the CSV's header row exactly t,held,released,broken_bonds,platen_force,platen_gap;
#   held + released equal to the first row's held (released 0 there) within 1e-12
#   relative at every row, recomputed here from the printed digits;
#   broken bonds 0 at t = 0, never falling, some broken by the end, and released
#   rising at every row; the crushed core releases more than the still one, which
#   breaks no bond; the platen gap closing at 2 x speed;
#   the platen force rising then falling: rising from t = 0.25 s to 0.5 s, its
#   largest value at an inner row, at least 3 x its value at t = 0.25 s, and the
#   last row below 0.85 x that peak;
#   the platens seated: by t = 0.5 s (strain 0.23%) each platen touches at least
#   10% of (R / r_mean)^2 spheres, the number of mean spheres across the core's
#   section (a flat end layer touches ~40%; platens on the few spheres that
#   protrude from a rough end touch 1 to 3);
#   the VTK XML files read back with python3-vtk9 (vtkXMLUnstructuredGridReader):
#   points = spheres, line cells = bonds, the bonds not intact = the CSV's
#   broken_bonds at the frame's time, sum(concentration x cell_volume) = the
#   CSV's held at that time (1e-9), every centre inside the core's outline, the
#   .pvd naming every frame at its time; the PNG's signature and size;
#   refusals: exit code 2 and one sentence naming the option (among them a
#   --vtk-every whose rounding to whole CSV intervals gives more than 1001
#   frames, and a speed above 1e-3 x the core's wave speed), and --help.
# Last line "N passed, N failed"; exits non-zero on a failure.
b=${1:-build}
to=${TEST_TIMEOUT:-120}
. "$(dirname "$0")/examples_lib.sh"
small="--n 400 --t-end 3 --speed 0.05 --csv-every 0.05 --vtk-every 0.5"

# shellcheck disable=SC2086
runs_ok "the crushed run" "$tmp/c" crush3d $small
# shellcheck disable=SC2086
runs_ok "the still run" "$tmp/s" crush3d $small --speed 0
header_is "$tmp/c/crush3d_gas.csv" "t,held,released,broken_bonds,platen_force,platen_gap"

py_checks <<'EOF'
import csv, os, struct
def rows(d):
    with open(os.path.join(tmp, d, 'crush3d_gas.csv')) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
c, s = rows('c'), rows('s')
h0 = c[0]['held']
check(len(c) in (61, 62) and c[0]['t'] == 0 and c[0]['released'] == 0 and abs(c[-1]['t'] - 3) < 1e-9 and
      all(0 < c[k + 1]['t'] - c[k]['t'] <= 0.0501 for k in range(len(c) - 1)),
      'csv rows %d from t = 0 (released 0) to 3 every 0.05' % len(c))
worst = max(abs(r['held'] + r['released'] - h0) / h0 for r in c + s)
check(worst <= 1e-12, 'held + released = initial at every row of both runs (worst %.2e)' % worst)
check(abs(s[0]['held'] - h0) <= 1e-12 * h0, 'the still run starts with the same amount')
b = [r['broken_bonds'] for r in c]
check(b[0] == 0 and all(b[k + 1] >= b[k] for k in range(len(b) - 1)) and b[-1] > 0,
      'broken bonds from 0, never falling, %d by the end' % b[-1])
check(all(c[k + 1]['released'] > c[k]['released'] for k in range(len(c) - 1)), 'released rises at every row')
check(all(r['broken_bonds'] == 0 for r in s), 'the still core breaks no bond')
first = next(k for k in range(len(b)) if b[k] > 0)
later = [k for k in range(first + 1, len(c)) if c[k]['released'] - s[k]['released'] > 1e-6 * h0]
check(c[-1]['released'] > s[-1]['released'] and later and later[0] < len(c) - 1,
      'crushing releases more: %.6f against %.6f (first break at t = %g, apart from t = %g)' % (
          c[-1]['released'] / h0, s[-1]['released'] / h0, c[first]['t'], c[later[0]]['t'] if later else -1))
check(all(abs(s[k]['released'] - c[k]['released']) <= 1e-12 * h0 for k in range(first)),
      'the two runs release the same amount until the first break')
gap0 = c[0]['platen_gap']
check(all(abs(r['platen_gap'] - (gap0 - 0.1 * r['t'])) <= 1e-8 * gap0 for r in c), 'the gap closes at 2 x 0.05 m/s')
f = [r['platen_force'] for r in c]
kp = max(range(len(f)), key=lambda k: f[k])
k1 = min(range(len(c)), key=lambda k: abs(c[k]['t'] - 0.25)); k2 = min(range(len(c)), key=lambda k: abs(c[k]['t'] - 0.5))
check(0 < f[k1] < f[k2] and k2 < kp < len(f) - 1 and f[kp] >= 3 * f[k1] and f[-1] < 0.85 * f[kp],
      'platen force rises then falls: %.4g at t = 0.25, %.4g at 0.5, peak %.4g at t = %g, %.4g at the end' % (
          f[k1], f[k2], f[kp], c[kp]['t'], f[-1]))

try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except Exception:
    vtk = None
    print('skip: /usr/bin/python3 cannot import vtk (Debian: python3-vtk9), the VTK read-back not run')
if vtk:
    import xml.etree.ElementTree as ET
    out = open(os.path.join(tmp, 'c.out')).read()
    nsph = int(out.split('crush3d: ')[1].split(' spheres')[0]); nb = int(out.split('packed in ')[1].split('), ')[1].split(' bonds')[0])
    radius = float(out.split('radius ')[1].split(' m')[0])
    ent = [(float(e.get('timestep')), int(e.get('part')), e.get('file'))
           for e in ET.parse(os.path.join(tmp, 'c', 'crush3d.pvd')).getroot().iter('DataSet')]
    check(len(ent) in (14, 16) and abs(ent[-1][0] - 3) < 1e-9 and all(ent[2 * k] == (ent[2 * k][0], 0, 'crush3d_particles_%04d.vtu' % k) and
                                 ent[2 * k + 1] == (ent[2 * k][0], 1, 'crush3d_bonds_%04d.vtu' % k) and
                                 abs(ent[2 * k][0] - 0.5 * k) < 0.01 for k in range(7)), 'crush3d.pvd: 7 frames, 0.5 s apart')
    def read(name):
        r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(os.path.join(tmp, 'c', name)); r.Update()
        return r.GetOutput()
    def zr(k):
        p = read('crush3d_particles_%04d.vtu' % k)
        return vtk_to_numpy(p.GetPoints().GetData())[:, 2].copy(), vtk_to_numpy(p.GetPointData().GetArray('radius')).copy()
    z0, r0 = zr(0); z1, _ = zr(1)
    lo, hi, t1 = (z0 - r0).min(), (z0 + r0).max(), ent[2][0]
    need = 0.1 * (radius / r0.mean()) ** 2
    n_lo = int((z1 - r0 < lo + 0.05 * t1).sum()); n_hi = int((z1 + r0 > hi - 0.05 * t1).sum())
    check(n_lo >= need and n_hi >= need, 'platens seated at t = %g (strain %.2f%%): %d and %d spheres touch, need %.1f' % (
        t1, 100 * 0.1 * t1 / (hi - lo), n_lo, n_hi, need))
    for k in range(7):
        p, l = read('crush3d_particles_%04d.vtu' % k), read('crush3d_bonds_%04d.vtu' % k)
        row = min(c, key=lambda q: abs(q['t'] - ent[2 * k][0]))
        check(abs(row['t'] - ent[2 * k][0]) <= 1e-6, 'frame %d at t = %g, a csv row' % (k, ent[2 * k][0]))
        pd = p.GetPointData()
        conc = vtk_to_numpy(pd.GetArray('concentration')); vol = vtk_to_numpy(pd.GetArray('cell_volume'))
        pts = vtk_to_numpy(p.GetPoints().GetData())
        intact = vtk_to_numpy(l.GetCellData().GetArray('intact'))
        held = float((conc * vol).sum())
        cx, cy = pts[:, 0].mean(), pts[:, 1].mean()
        rho = ((pts[:, 0] - cx) ** 2 + (pts[:, 1] - cy) ** 2) ** 0.5
        check(p.GetNumberOfPoints() == nsph and l.GetNumberOfCells() == nb and l.GetNumberOfPoints() == nsph and
              all(pd.GetArray(a) is not None for a in ('radius', 'intact_bonds', 'exposed', 'velocity', 'force')) and
              pd.GetArray('velocity').GetNumberOfComponents() == 3,
              'frame %d: %d spheres, %d bonds, arrays' % (k, p.GetNumberOfPoints(), l.GetNumberOfCells()))
        check(int((intact == 0).sum()) == row['broken_bonds'], 'frame %d: %d bonds not intact, csv %d' % (
            k, int((intact == 0).sum()), row['broken_bonds']))
        check(abs(held - row['held']) <= 1e-9 * h0, 'frame %d: sum c V = %.10g, csv held %.10g' % (k, held, row['held']))
        check(rho.max() < radius * 1.02 and conc.min() >= 0 and conc.max() <= 1, 'frame %d: centres inside the outline, 0 <= c <= 1' % k)
png = open(os.path.join(tmp, 'c', 'crush3d_slices.png'), 'rb').read()
w, h = struct.unpack('>II', png[16:24])
check(png[:8] == b'\x89PNG\r\n\x1a\n' and png[12:16] == b'IHDR' and w > 300 and h > 300, 'png %d x %d' % (w, h))
EOF

# refused NAME "ARGS" NEEDLE: exit code 2, stderr names NEEDLE, nothing run
refused() { refused_run "$1" crush3d "$2" "$3" crush3d_gas.csv; }
refused "a value that is not a number" "--n abc" "--n"
refused "a value out of range" "--dm -1" "--dm"
refused "an unknown option" "--bogus 1" "--bogus"
refused "r-min above r-max" "--n 400 --r-min 2 --r-max 1" "--r-min 2"
refused "a loading that is not quasi-static" "--n 400 --speed 0.5 --t-end 1" "--speed 0.5"
refused "too many VTK frames" "--n 400 --t-end 10 --vtk-every 0.001" "--vtk-every 0.001"
refused "too many VTK frames after the rounding to whole CSV steps" "--n 50 --t-end 10 --vtk-every 0.01 --csv-every 0.007" "--vtk-every 0.01"
refused "platens travelling too far" "--n 400 --t-end 100 --speed 0.4 --vtk-every 1" "--t-end 100"
refused "a core above 1e5 spheres without --force" "--n 200000" "--n 200000"
refused "work above the limit" "--n 400 --t-end 1e4 --speed 0 --vtk-every 100" "--force"
help_lists "--help lists the options" crush3d --tensile --print-config
summary
