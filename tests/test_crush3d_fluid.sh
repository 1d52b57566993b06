#!/bin/sh
# tests/test_crush3d_fluid.sh BUILD - examples/crush3d_fluid on a small core
# (--n 150, about 140 spheres, to t = 0.4 s) in its D3Q19 gas, three runs of the
# same core: with the gas's force at --rho-gas 0.05 (a), with no gas force
# (--rho-gas 0: the gas still takes the released gas and sets c_env; b), and
# crush3d (perfect sink, no gas; c):
#   the CSV's header row exactly
#   t,held,fluid,outflow,released,initial,broken_bonds,platen_force,platen_gap,max_speed;
#   held + fluid + outflow = initial and fluid + outflow = released within 1e-12
#   of the initial at every row, recomputed here from the printed digits;
#   the released gas in the fluid: fluid > 0 and outflow > 0 after t = 0;
#   the gas on the spheres: (b)'s platen force equal to crush3d's at every row
#   (10 digits: without a gas force the DEM is crush3d's), (a)'s differing from it
#   by more than 1e-6 relative by the end, and the fluid force on the exposed
#   spheres (the VTK's fluid_force) pointing outward from the axis on the whole,
#   as the gas leaving the core drags them;
#   the gas on the desorption: the gas around the core slows it, released in (b)
#   below crush3d's by more than 0.5% of it at the end (c_env = 0 there);
#   the .vti read back with python3-vtk9 (vtkXMLImageDataReader): the lattice's
#   dimensions as printed, sum over non-solid cells of (density - 1) dx^3 /
#   rho_scale = the CSV's fluid at the frame's time (1e-9 of the initial), speed =
#   |velocity|; the spheres' .vtu: points = spheres; the .pvd naming every frame;
#   the PNG's signature; the cost split's four bench lines adding to 100%;
#   refusals: exit code 2 and one sentence naming the option, and --help.
# Last line "N passed, N failed"; exits non-zero on a failure.
b=${1:-build}
to=${TEST_TIMEOUT:-180}
. "$(dirname "$0")/examples_lib.sh"
small="--n 150 --t-end 0.4 --csv-every 0.05 --vtk-every 0.2"

# shellcheck disable=SC2086
runs_ok "the run with the gas force" "$tmp/a" crush3d_fluid $small --rho-gas 0.05
# shellcheck disable=SC2086
runs_ok "the run without the gas force" "$tmp/b" crush3d_fluid $small --rho-gas 0
# shellcheck disable=SC2086
runs_ok "crush3d on the same core" "$tmp/c" crush3d $small
header_is "$tmp/a/crush3d_fluid_gas.csv" "t,held,fluid,outflow,released,initial,broken_bonds,platen_force,platen_gap,max_speed"

py_checks <<'EOF'
import csv, math, os, re, struct
def rows(d, name):
    with open(os.path.join(tmp, d, name)) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
a, bb = rows('a', 'crush3d_fluid_gas.csv'), rows('b', 'crush3d_fluid_gas.csv')
c = rows('c', 'crush3d_gas.csv')
h0 = a[0]['initial']
check(len(a) >= 8 and a[0]['t'] == 0 and abs(a[-1]['t'] - 0.4) < 1e-9 and len(a) == len(bb) == len(c),
      'csv rows: %d, %d and %d from t = 0 to 0.4' % (len(a), len(bb), len(c)))
check(abs(h0 - c[0]['held']) <= 1e-12 * h0 and all(r['initial'] == h0 for r in a + bb),
      'the same initial amount in the three runs, every row')
worst = max(abs(r['held'] + r['fluid'] + r['outflow'] - r['initial']) / h0 for r in a + bb)
check(worst <= 1e-12, 'held + fluid + outflow = initial at every row of both gas runs (worst %.2e)' % worst)
worst2 = max(abs(r['fluid'] + r['outflow'] - r['released']) / h0 for r in a + bb)
check(worst2 <= 1e-12, 'fluid + outflow = released at every row (worst %.2e)' % worst2)
check(all(r['fluid'] > 0 and r['outflow'] > 0 for r in a[1:] + bb[1:]) and a[0]['fluid'] == 0,
      'the released gas in the fluid: fluid and outflow > 0 after t = 0 (fluid %.4g, out %.4g of the initial at the end)'
      % (a[-1]['fluid'] / h0, a[-1]['outflow'] / h0))
same = all(abs(x['platen_force'] - y['platen_force']) <= 1e-9 * max(1.0, abs(y['platen_force'])) for x, y in zip(bb, c))
check(same, 'no gas force: the platen force is crush3d\'s at every row (%.10g and %.10g at the end)'
      % (bb[-1]['platen_force'], c[-1]['platen_force']))
d = abs(a[-1]['platen_force'] - c[-1]['platen_force']) / abs(c[-1]['platen_force'])
check(c[-1]['platen_force'] > 0 and d > 1e-6, 'the gas force moves the spheres: platen force %.10g against %.10g (%.2e)'
      % (a[-1]['platen_force'], c[-1]['platen_force'], d))
check(bb[-1]['released'] < 0.995 * c[-1]['released'],
      'the gas around the core slows the desorption: released %.6g against %.6g into a perfect sink'
      % (bb[-1]['released'] / h0, c[-1]['released'] / h0))
out = open(os.path.join(tmp, 'a.out')).read()
m = re.search(r'lattice (\d+) x (\d+) x (\d+) = \d+ cells of dx = ([0-9.e+-]+) m', out)
cost = [float(x) for x in re.findall(r'^bench: crush3d_fluid_cost_\w+ [0-9.]+ s ([0-9.]+)%$', out, re.M)]
check(len(cost) == 4 and abs(sum(cost) - 100) < 0.3, 'the cost split: four bench lines, %s%%' % cost)
png = open(os.path.join(tmp, 'a', 'crush3d_fluid_slice.png'), 'rb').read()
w, h = struct.unpack('>II', png[16:24])
check(png[:8] == b'\x89PNG\r\n\x1a\n' and png[12:16] == b'IHDR' and w > 300 and h > 200, 'png %d x %d' % (w, h))
pvd = open(os.path.join(tmp, 'a', 'crush3d_fluid.pvd')).read()
times = [float(x) for x in re.findall(r'timestep="([^"]+)" group="" part="0" file="crush3d_fluid_grid_\d{4}.vti"', pvd)]
check(len(times) >= 3 and times[0] == 0 and abs(times[-1] - 0.4) < 1e-9 and
      pvd.count('crush3d_fluid_particles_') == len(times) == pvd.count('crush3d_fluid_bonds_'),
      'the pvd names %d frames of grid, spheres and bonds, t = 0 to 0.4' % len(times))
try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError:
    vtk = None
    print('skip: /usr/bin/python3 cannot import vtk (Debian: python3-vtk9), the VTK read-back not run')
if vtk and m:
    nx, ny, nz, dx = int(m.group(1)), int(m.group(2)), int(m.group(3)), float(m.group(4))
    for k, t in enumerate(times):
        r = vtk.vtkXMLImageDataReader(); r.SetFileName(os.path.join(tmp, 'a', 'crush3d_fluid_grid_%04d.vti' % k)); r.Update()
        im = r.GetOutput()
        cd = im.GetCellData()
        rho = vtk_to_numpy(cd.GetArray('density')); ty = vtk_to_numpy(cd.GetArray('cell_type'))
        vel = vtk_to_numpy(cd.GetArray('velocity')); sp = vtk_to_numpy(cd.GetArray('speed'))
        dims = im.GetDimensions()
        mass = float(((rho - 1.0) * (ty != 1)).sum()) * dx ** 3 / 0.1
        row = min(a, key=lambda q: abs(q['t'] - t))
        check(dims == (nx + 1, ny + 1, nz + 1) and abs(row['t'] - t) < 1e-9 and abs(mass - row['fluid']) <= 1e-9 * h0,
              'vti %d: %s points, gas %.10g against the csv\'s %.10g at t = %g' % (k, dims, mass, row['fluid'], t))
        check(float(abs(sp - (vel ** 2).sum(axis=1) ** 0.5).max()) <= 1e-12 * max(1.0, float(sp.max())),
              'vti %d: speed = |velocity|' % k)
    r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(os.path.join(tmp, 'a', 'crush3d_fluid_particles_%04d.vtu' % (len(times) - 1))); r.Update()
    p = r.GetOutput()
    pts = vtk_to_numpy(p.GetPoints().GetData()); ff = vtk_to_numpy(p.GetPointData().GetArray('fluid_force'))
    ex = vtk_to_numpy(p.GetPointData().GetArray('exposed'))
    n = int(re.search(r'crush3d_fluid: (\d+) spheres', out).group(1))
    cx, cy = pts[:, 0].mean(), pts[:, 1].mean()
    rad = 0.0
    for q in range(len(pts)):
        if ex[q]:
            rx, ry = pts[q, 0] - cx, pts[q, 1] - cy
            rr = math.hypot(rx, ry)
            if rr > 0: rad += (ff[q, 0] * rx + ff[q, 1] * ry) / rr
    tot = float(abs(ff[:, :2]).sum())
    check(p.GetNumberOfPoints() == n and rad > 0.1 * tot,
          'vtu: %d spheres; the fluid force on the exposed spheres points outward (radial sum %.4g N of %.4g)' % (n, rad, tot))
EOF

# refused NAME "ARGS" NEEDLE: exit code 2, stderr names NEEDLE, nothing written
refused() { refused_run "$1" crush3d_fluid "$2" "$3" crush3d_fluid_gas.csv; }
refused "a value that is not a number" "--cell abc" "--cell"
refused "a cell out of range" "--cell 0.01" "--cell"
refused "a negative gas density" "--rho-gas -1" "--rho-gas"
refused "no lattice step" "--lbm-every 0" "--lbm-every"
refused "an unknown option" "--bogus 1" "--bogus"
refused "r-min above r-max" "--n 150 --r-min 2 --r-max 1" "--r-min 2"
refused "tau below 0.505" "--n 150 --t-end 0.4 --nu 0.01" "--nu 0.01"
refused "tau above 50" "--n 150 --t-end 0.4 --nu 1e5" "--nu 100000"
refused "more lattice steps than steps" "--n 150 --t-end 0.01 --lbm-every 1000" "--lbm-every 1000"
refused "a lattice above the limits" "--n 150 --t-end 0.4 --cell 0.1 --margin 1000" "--force"
refused "a loading that is not quasi-static" "--n 150 --speed 0.5 --t-end 0.4" "--speed 0.5"
help_lists "--help lists the options" crush3d_fluid --rho-scale --lbm-every
summary
