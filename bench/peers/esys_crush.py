# esys_crush.py - the crushing scene of bench/bench_dem.c in Esys-Particle.
#
# Run by bench/peers/esys_crush.sh as
#   mpirun --allow-run-as-root -np 2 esysparticle bench/peers/esys_crush.py
# (rank 0 is the master running this script, rank 1 the single worker that
# holds every particle). Settings come from the environment:
#   ESYS_ROWS, ESYS_COLS   the hexagonal sample (default 68 x 30: 2006 disks)
#   ESYS_STEPS             timed steps (default 2000)
# It prints "# " lines and one line "esys: n=<disks> bonds=<b> steps=<s>
# seconds=<wall time of run()> worker_cpu=<CPU s of the worker in run(), from
# /proc, -1 if unknown> master_cpu=<CPU s of this master in run()>" that the
# shell script turns into bench: lines. ESYS_CHECK=1 instead steps with
# runTimeStep() and prints the roof force every ESYS_STEPS / 5 steps (compare
# bench_dem --rows R --cols C --steps S --check).
#
# THE SCENE (bench/bench_sample.h's bs_spec_esys, which bench/bench_dem.c
# steps; parameter for parameter)
# Sealed hexagonal packing of r = 1 disks as dem_hex_build lays it out (even
# rows cols disks at x = r + 2 r i, odd rows cols - 1 at x = 2 r + 2 r i,
# y = r + k sqrt(3) r), mass pi r^2 given to each SimpleSphere (dem.h's
# density 1 per unit thickness; Esys derives the moment of inertia itself,
# not checked here), a rotational bond (RotBondPrms, scaling off so the stiffnesses
# are spring constants) on every touching pair: kn = 1e4, ks = 5e3,
# kb = 1e3, torsion 1e3 (no role in 2D); breaking forces from bench_dem's
# 100 Pa strengths on a section of width 2 r: normal and shear 200 N, bending
# moment 100 * I / R_b = 66.7 N m (Esys applies its own breaking criterion
# to these, not dem.h's; no bond is near breaking in the timed steps). Frictional contacts (RotFrictionPrms kn = 1e4, kt = 5e3,
# mu = 0.5) excluded on bonded pairs (createExclusion), elastic frictionless
# walls (NRotElasticWallPrms kn = 1e4) moved by a Python Runnable by
# +-0.01 m/s * dt every step, viscous damping 0.05 / s on translation and
# rotation (DampingPrms / RotDampingPrms), dt = 0.1 dt_crit computed as
# dem_critical_dt does. Verlet distance 0.2 r (dem.h's skin).
# Check (ESYS_CHECK=1, 2000 steps): the roof force after 400, 800, ... 2000
# steps is 67.75, 127.9, 201.7, 262.2, 334.2 N here and 67.75, 127.9, 201.8,
# 261.7, 334.0 N in dem.h (--check): the same scene and loading, as far as
# the normal springs and the walls go (uniaxial squeezing barely engages the
# shear and bending springs).
import math
import os
import sys
import time

from esys.lsm import (LsmMpi, Runnable, RotBondPrms, RotFrictionPrms, NRotElasticWallPrms,
                      DampingPrms, RotDampingPrms)
from esys.lsm.util import Vec3, BoundingBox
from esys.lsm.geometry import SimpleSphere, TaggedIdConnection

ROWS = int(os.environ.get("ESYS_ROWS", "68"))
COLS = int(os.environ.get("ESYS_COLS", "30"))
STEPS = int(os.environ.get("ESYS_STEPS", "2000"))
R = 1.0
MASS = math.pi * R * R
INERTIA = 0.5 * MASS * R * R
BOND_KN, BOND_KS, BOND_KB = 1e4, 5e3, 1e3
CONTACT_KN, CONTACT_KT, MU = 1e4, 5e3, 0.5
STRENGTH = 100.0
DAMPING = 0.05
SKIN = 0.2 * R
PLATE_SPEED = 0.01


def hex_sample(rows, cols, r):
    """Positions and links exactly as dem_hex_build (sealed sides) makes them."""
    dy = math.sqrt(3.0) * r
    start, pos = [], []
    for k in range(rows):
        n = cols if k % 2 == 0 else cols - 1
        start.append(len(pos))
        x0 = r if k % 2 == 0 else 2 * r
        for i in range(n):
            pos.append((x0 + 2 * r * i, r + dy * k))

    def index(k, i):
        n = cols if k % 2 == 0 else cols - 1
        return start[k] + i if 0 <= i < n else -1

    links = []
    for k in range(rows):
        n = cols if k % 2 == 0 else cols - 1
        up = -1 if k % 2 == 0 else 0
        for i in range(n):
            p = start[k] + i
            right = index(k, i + 1)
            if right >= 0:
                links.append((p, right))
            if k + 1 == rows:
                continue
            for q in (index(k + 1, i + up), index(k + 1, i + up + 1)):
                if q >= 0:
                    links.append((p, q))
    return pos, links


def worker_cpu_seconds():
    """CPU seconds (user + system) so far of the other esysparticle processes
    started by the same parent (the worker ranks), from /proc; None if unknown.
    The machine is shared, so wall time alone mixes in other jobs' load."""
    try:
        ppid, me, total, found = os.getppid(), os.getpid(), 0.0, False
        tick = float(os.sysconf("SC_CLK_TCK"))
        for d in os.listdir("/proc"):
            if not d.isdigit() or int(d) == me:
                continue
            try:
                with open("/proc/%s/stat" % d) as f:
                    st = f.read()
            except OSError:
                continue
            name = st[st.index("(") + 1:st.rindex(")")]
            fields = st[st.rindex(")") + 2:].split()
            if name.startswith("esysparticle") and int(fields[1]) == ppid:
                total += (int(fields[11]) + int(fields[12])) / tick
                found = True
        return total if found else None
    except (OSError, ValueError):
        return None


class WallMover(Runnable):
    """Moves the two plates towards each other by v dt before every step."""

    def __init__(self, sim, dt):
        Runnable.__init__(self)
        self.sim = sim
        self.d_floor = Vec3(0.0, PLATE_SPEED * dt, 0.0)
        self.d_roof = Vec3(0.0, -PLATE_SPEED * dt, 0.0)

    def run(self):
        self.sim.moveWallBy("floor", self.d_floor)
        self.sim.moveWallBy("roof", self.d_roof)


def main():
    k = max(BOND_KN, BOND_KS, CONTACT_KN, CONTACT_KT)
    dt_crit = min(math.sqrt(MASS / k), math.sqrt(INERTIA / (k * R * R + BOND_KB)))
    dt = 0.1 * dt_crit
    pos, links = hex_sample(ROWS, COLS, R)
    top = max(p[1] for p in pos)
    width = 2 * R * COLS

    t_setup = time.time()
    sim = LsmMpi(numWorkerProcesses=1, mpiDimList=[1, 1, 1])
    sim.initNeighbourSearch(particleType="RotSphere", gridSpacing=2.5 * R, verletDist=SKIN)
    sim.force2dComputations(True)  # after initNeighbourSearch: before it the worker crashes
    sim.setSpatialDomain(BoundingBox(Vec3(-4 * R, -4 * R, 0.0), Vec3(width + 4 * R, top + 5 * R, 0.0)))
    sim.setTimeStepSize(dt)
    sim.setNumTimeSteps(STEPS)
    # in bulk: one createParticles and one createConnections call
    sim.createParticles([SimpleSphere(Vec3(x, y, 0.0), R, i, 0, MASS) for i, (x, y) in enumerate(pos)])
    sim.createConnections([TaggedIdConnection(a, b, 0) for a, b in links])
    sim.createInteractionGroup(RotBondPrms(
        name="bonds", normalK=BOND_KN, shearK=BOND_KS, torsionK=BOND_KB, bendingK=BOND_KB,
        normalBrkForce=STRENGTH * 2 * R, shearBrkForce=STRENGTH * 2 * R,
        torsionBrkForce=1e30, bendingBrkForce=STRENGTH * (2 * R ** 3 / 3) / R,
        tag=0, scaling=False))
    sim.createInteractionGroup(RotFrictionPrms(
        name="friction", normalK=CONTACT_KN, dynamicMu=MU, staticMu=MU, shearK=CONTACT_KT,
        scaling=False))
    sim.createExclusion("bonds", "friction")
    sim.createWall(name="floor", posn=Vec3(0.0, 0.0, 0.0), normal=Vec3(0.0, 1.0, 0.0))
    sim.createWall(name="roof", posn=Vec3(0.0, top + R, 0.0), normal=Vec3(0.0, -1.0, 0.0))
    sim.createInteractionGroup(NRotElasticWallPrms(name="floor_wall", wallName="floor", normalK=CONTACT_KN))
    sim.createInteractionGroup(NRotElasticWallPrms(name="roof_wall", wallName="roof", normalK=CONTACT_KN))
    sim.createInteractionGroup(DampingPrms(type="Damping", name="damping", viscosity=DAMPING,
                                           maxIterations=100))
    sim.createInteractionGroup(RotDampingPrms(name="rot_damping", viscosity=DAMPING, maxIterations=100))
    mover = WallMover(sim, dt)  # kept in a variable: a collected Runnable crashes run()
    sim.addPreTimeStepRunnable(mover)
    n = sim.getNumParticles()  # queried before run(): afterwards the master hangs
    t_setup = time.time() - t_setup
    print("# esys: %d x %d sample, %d disks, %d bonds, dt = %.4g s, %d steps, set-up %.2f s"
          % (ROWS, COLS, n, len(links), dt, STEPS, t_setup))
    sys.stdout.flush()
    if os.environ.get("ESYS_CHECK"):
        for s in range(STEPS):
            sim.runTimeStep()
            if (s + 1) % max(1, STEPS // 5) == 0:
                f = sim.getWallForce("roof")
                print("# esys check: step %d roof force %.6g %.6g" % (s + 1, f[0], f[1]))
        sys.stdout.flush()
        sim.exit()
        return
    w0, c0 = worker_cpu_seconds(), time.process_time()
    t0 = time.time()
    sim.run()
    seconds = time.time() - t0
    w1, c1 = worker_cpu_seconds(), time.process_time()
    wcpu = w1 - w0 if w0 is not None and w1 is not None else -1.0
    print("esys: n=%d bonds=%d steps=%d seconds=%.6f worker_cpu=%.3f master_cpu=%.3f"
          % (n, len(links), STEPS, seconds, wcpu, c1 - c0))
    sys.stdout.flush()


main()
