# Regenerates the two GenGeo sample files of this directory (python3-gengeo 1.4,
# Debian): PATH=/usr/bin:$PATH /usr/bin/python3 make_gengeo_samples.py
# The random packing is not bit-reproducible across runs (GenGeo seeds itself);
# tests/test_geometry.c checks gengeo_random2d.geo's counts (92, 154): update
# them if you regenerate it. GenGeo's particle ids come from a process-wide
# counter and are written in grid-cell order, not insertion order: the stored
# hex block was made in a run of its own (ids 0..55); made after the random
# packing, as here, its ids start after the packing's (same geometry).
import math
from gengeo import *

# a random 2D packing with bonds: MNTable2D + InsertGenerator2D + generateBonds
minP = Vector3(0.0, 0.0, 0.0); maxP = Vector3(6.0, 6.0, 0.0)
box = BoxWithLines2D(minP, maxP)
for a, b in ((minP, Vector3(0, 6, 0)), (minP, Vector3(6, 0, 0)),
             (maxP, Vector3(0, 6, 0)), (maxP, Vector3(6, 0, 0))):
    box.addLine(Line2D(a, b))
mnt = MNTable2D(minP, maxP, 2.5, 1)
gen = InsertGenerator2D(0.2, 0.5, 1000, 1000, 1.0e-6, True)
gen.generatePacking(box, mnt, 0, 1)
mnt.generateBonds(0, 1.0e-5, 0)
mnt.write("gengeo_random2d.geo", 1)

# a hexagonal block, 8 x 7 particles of radius 0.5, bottom row tag 2, top row
# tag 3, bonds tagged 7
r, nx, ny = 0.5, 8, 7
mnt = MNTable2D(Vector3(-1, -1, 0), Vector3(nx * 2 * r + 1, ny * math.sqrt(3) * r + 1, 0),
                2.5 * r, 1)
mnt.setOutputPrecision(12)
for j in range(ny):
    for i in range(nx):
        s = Sphere(Vector3(r + 2 * r * i + (r if j % 2 else 0), r + math.sqrt(3) * r * j, 0), r)
        s.setTag(2 if j == 0 else (3 if j == ny - 1 else 1))
        mnt.insert(s, 0)
mnt.generateBonds(0, 1e-5, 7)
mnt.write("gengeo_hexblock2d.geo", 1)
