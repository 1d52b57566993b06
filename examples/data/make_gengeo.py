# Makes the GenGeo samples of this directory (python3-gengeo 1.4, Debian):
#   cd examples/data && PATH=/usr/bin:$PATH /usr/bin/python3 make_gengeo.py [2d] [3d]
# InsertGenerator2D / InsertGenerator3D fill a box with random non-overlapping
# disks / spheres, radii uniform in [r_min, r_max], each new particle placed to
# touch its neighbours (GenGeo's insertion algorithm; not bit-reproducible: GenGeo
# seeds itself). generateBonds(0, 1e-5, 0) lists the touching pairs (gap below
# 1e-5), which the uniform rule of examples/calibrate.c uses as its contacts.
# Thickness in mean diameters d = r_min + r_max:
#   gengeo2d_r2.geo  2D, radii 0.25..0.5  (1:2), box 30 x 30   (40 d)
#   gengeo2d_r4.geo  2D, radii 0.125..0.5 (1:4), box 25 x 25   (40 d)
#   gengeo3d_r2.geo  3D, radii 0.25..0.5  (1:2), box 10^3      (13.3 d)
#   gengeo3d_r4.geo  3D, radii 0.125..0.5 (1:4), box 6^3       (9.6 d; GenGeo fills the
#                    gaps with small spheres: 11300 of them in a box of 10)
from gengeo import *

def box2d(side):
    lo, hi = Vector3(0, 0, 0), Vector3(side, side, 0)
    box = BoxWithLines2D(lo, hi)
    for a, b in ((lo, Vector3(0, side, 0)), (lo, Vector3(side, 0, 0)),
                 (hi, Vector3(0, side, 0)), (hi, Vector3(side, 0, 0))):
        box.addLine(Line2D(a, b))
    return lo, hi, box

def box3d(side):
    lo, hi = Vector3(0, 0, 0), Vector3(side, side, side)
    box = BoxWithPlanes3D(lo, hi)
    for p, n in ((lo, Vector3(1, 0, 0)), (lo, Vector3(0, 1, 0)), (lo, Vector3(0, 0, 1)),
                 (hi, Vector3(-1, 0, 0)), (hi, Vector3(0, -1, 0)), (hi, Vector3(0, 0, -1))):
        box.addPlane(Plane(p, n))
    return lo, hi, box

def make(name, dim, side, rmin, rmax):
    if dim == 2:
        lo, hi, box = box2d(side)
        mnt = MNTable2D(lo, hi, 2.5 * rmax, 1)
        gen = InsertGenerator2D(rmin, rmax, 1000, 1000, 1.0e-6, True)
    else:
        lo, hi, box = box3d(side)
        mnt = MNTable3D(lo, hi, 2.5 * rmax, 1)
        gen = InsertGenerator3D(rmin, rmax, 1000, 1000, 1.0e-6, True)
    mnt.setOutputPrecision(10)
    gen.generatePacking(box, mnt, 0, 1)
    mnt.generateBonds(0, 1.0e-5, 0)
    mnt.write(name, 1)

import sys
which = sys.argv[1:] or ["2d", "3d"]
if "2d" in which:
    make("gengeo2d_r2.geo", 2, 30.0, 0.25, 0.5)
    make("gengeo2d_r4.geo", 2, 25.0, 0.125, 0.5)
if "3d" in which:
    make("gengeo3d_r2.geo", 3, 10.0, 0.25, 0.5)
    make("gengeo3d_r4.geo", 3, 6.0, 0.125, 0.5)
