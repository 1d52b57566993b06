/* lbm.h - D2Q9 and D3Q19 lattice Boltzmann gas for coaldiff, header-only C99.

   The gas a breaking coal sample releases, as a weakly compressible isothermal
   fluid on a D2Q9 lattice: fused stream-and-collide steps (BGK or TRT, Guo's
   body force), walls, moving walls, open edges (Zou-He, outflow), porous cells
   (Brinkman), moving disks as partially saturated cells (Noble-Torczynski) with
   the force and torque on each, and the coupling a particle code needs (each
   particle's released gas into the cells around it, the gas next to it read
   back). For hosts in C or C++ that bring their own particles as plain arrays:
   this header includes no other module. Lattice units throughout (dx = dt = 1),
   names as in Krueger et al., The Lattice Boltzmann Method (2017).

   CONFIGURATION (define before including)
     LBM_REAL   floating type of the populations and of every caller array
                (default double). The budgets (outflow, added, removed,
                wall_force) and lbm_stats are accumulated in double.
     LBM_FN     function attributes (default static inline)

   API, IN THE ORDER A USER CALLS IT
     lbm_units_check(nu, dx, dt, u_max, mach_max, &u)  tau and Mach number of a scene, checked
     lbm_tau_from_nu, lbm_nu_from_tau, lbm_dt_from_tau, lbm_to_lattice_velocity,
     lbm_to_lattice_accel                     unit conversion (SI <-> lattice)
     lbm_cells(nx, ny)                        cells of a grid (0: invalid size)
     lbm_work_bytes(nx, ny)                   bytes of the work block (populations, step scratch)
     g = lbm_default_grid()                   a cleared grid with the defaults (BGK, tau 1, periodic)
     e = lbm_default_edge(), d = lbm_default_disks()   cleared edge and disk views
     g.work = block; g.work_bytes = its size; lbm_attach(&g, nx, ny, type)
                                              lays the populations out in the block
     set g.tau, g.collision, g.magic, g.force, g.u_wall, g.left / g.right or
         g.bottom / g.top (edges), g.sigma / g.sigma_all (porous cells),
         g.obstacle, g.n_obstacles, g.obstacle_ux / _uy (labelled walls)
         g.psm_area, g.psm_weight (how partial cells are mapped and weighted)
     lbm_init_uniform(&g, rho, ux, uy), lbm_init_equilibrium(&g, rho[], ux[], uy[])
     lbm_set_populations(&g, c, f)            a cell's nine populations set by hand
     lbm_get_parity(&g, &odd), lbm_set_parity(&g, odd)   the layout's step parity: saved,
                                              and set before lbm_set_populations to resume a run
     lbm_check(&g, &where)                    full validation, one status per fault
     lbm_psm_map(&g, &disks, type, frac, owner)   moving disks -> LBM_PARTIAL cells
     lbm_psm_track_bytes(nx, ny, n), lbm_psm_update(&g, &disks, type, frac, owner, track, bytes)
                                              the same map, recomputed only where disks moved
     b = lbm_default_ibb(), lbm_ibb_capacity(&g, &disks)   a link list and its arrays' length
     lbm_ibb_map(&g, &disks, type, owner, &b); g.ibb = &b   disks -> interpolated bounce-back
                                              (after lbm_init_*; before each step if they move)
     lbm_ibb_fraction(dx, dy, i, r)           the wall fraction q of one link and a circle
     lbm_halo_count(&g, side), lbm_halo_pack(&g, side, buf, cap),
     lbm_halo_unpack(&g, side, buf, n)        a sub-grid's halo exchange (SUB-GRIDS):
                                              before each step, every side packed, sent,
                                              received and unpacked
     lbm_step(&g)                             one step; forces on the disks out
     lbm_add_mass(&g, n, cell[], dm[])        mass sources between steps
     lbm_release_capacity(&g, &disks, reach)  entries lbm_release's source list needs
     lbm_release(&g, &disks, reach, amount[], cell[], dm[], cap)  each disk's released
                                              gas into the cells around it
     lbm_sample(&g, &disks, reach, rho0, active[], excess[])  mean rho - rho0 around each disk
     lbm_hood_bytes(&g, &disks, reach), lbm_sample_keep(..., hood, bytes),
     lbm_release_kept(..., cap, hood, bytes)  the same sample, its neighbourhoods kept for
                                              the next release (no walk while they hold)
     lbm_cover_cell(&g, type, cell, to, drop)  a fluid cell turned solid, its mass handed on
     lbm_populations(&g, c, f)                a cell's nine post-collision populations
     lbm_moments(&g, rho[], ux[], uy[])       density and velocity fields
     lbm_obstacle_forces(&g, fx[], fy[], torque[], px[], py[])  force on each labelled obstacle
     lbm_get_stats(&g, &stats)                mass, density range, max |u|, Mach, tau, nu
     lbm_status_message(status)               text for any status
     lbm_cx(i), lbm_cy(i), lbm_opposite(i), lbm_weight(i), lbm_equilibrium(rho, ux, uy, feq)
                                              the lattice (c_i, -i, w_i, f_i^eq)
   In 3D (D3Q19; the same order, the same statuses, lbm_stats and lbm_status_message):
     lbm_cells3d(nx, ny, nz)                  cells of a grid (0: invalid size)
     lbm_work_bytes3d(nx, ny, nz)             bytes of the work block (one population set, in place)
     g = lbm_default_grid3d()                 a cleared grid (BGK, tau 1, every face periodic)
     s = lbm_default_spheres3d()              a cleared sphere view
     g.work = block; g.work_bytes = its size; lbm_attach3d(&g, nx, ny, nz, type)
     set g.tau, g.collision, g.magic, g.force[3], g.face[0..5] (periodic, wall with its
         velocity u, or outflow: THE 3D GAS)
     lbm_init_uniform3d(&g, rho, ux, uy, uz), lbm_init_equilibrium3d(&g, rho[], ux[], uy[], uz[])
     lbm_set_populations3d(&g, c, f)          a cell's 19 populations set by hand
     lbm_check3d(&g, &where)                  full validation, one status per fault
     lbm_psm_map3d(&g, &s, type, frac, owner) spheres -> LBM_PARTIAL cells (before each
                                              step if they move)
     lbm_step3d(&g)                           one step; forces and torques on the spheres out
     lbm_add_mass3d(&g, n, cell[], dm[])      mass sources between steps
     lbm_release_capacity3d(&g, &s, reach)    entries lbm_release3d's source list needs
     lbm_release3d(&g, &s, reach, amount[], cell[], dm[], cap)  each sphere's released
                                              gas into the cells around it
     lbm_sample3d(&g, &s, reach, rho0, active[], excess[])  mean rho - rho0 around each sphere
     lbm_cover_cell3d(&g, type, cell, to, drop)  a fluid cell turned solid, its mass handed on
     lbm_populations3d(&g, c, f)              a cell's 19 post-collision populations
     lbm_moments3d(&g, rho[], ux[], uy[], uz[])   density and velocity fields
     lbm_get_stats3d(&g, &stats)              mass, density range, max |u|, Mach, tau, nu
     lbm_cx3d(i), lbm_cy3d(i), lbm_cz3d(i), lbm_opposite3d(i), lbm_weight3d(i),
     lbm_equilibrium3d(rho, ux, uy, uz, feq)  the lattice (c_i, -i, w_i, f_i^eq)
   Every call that can fail returns LBM_OK (0) or a negative status: LBM_ERR_
   INVALID_ARGUMENT, BAD_TAU, UNSTABLE, NON_FINITE, BAD_CELL_TYPE, BAD_EDGE,
   MACH, WORK_SIZE, CAPACITY, NO_FLUID (-1 .. -10). A failed call leaves the
   state, the budgets and the caller's arrays as they were (scratch excepted:
   the work block's scratch parts, lbm_release's source list).

   EXAMPLE (a force-driven channel between two walls; compiles as it stands)
     #include <stdio.h>
     #include <stdlib.h>
     #include "lbm.h"
     int main(void) {
         enum { NX = 64, NY = 34 };
         static unsigned char type[NX * NY];
         lbm_grid g = lbm_default_grid();
         lbm_stats s;
         int x, t, st;
         for (x = 0; x < NX; ++x) type[x] = type[x + NX * (NY - 1)] = LBM_SOLID;
         g.work_bytes = lbm_work_bytes(NX, NY);
         g.work = malloc(g.work_bytes);
         st = lbm_attach(&g, NX, NY, type);
         g.collision = LBM_TRT;
         g.tau = 0.8;
         g.force[0] = 1e-6;
         if (st == LBM_OK) st = lbm_init_uniform(&g, 1, 0, 0);
         for (t = 0; t < 10000 && st == LBM_OK; ++t) st = lbm_step(&g);
         if (st == LBM_OK) st = lbm_get_stats(&g, &s);
         if (st == LBM_OK) printf("max |u| %g, Mach %g\n", s.u_max, s.mach);
         else fprintf(stderr, "%s\n", lbm_status_message(st));
         free(g.work);
         return st == LBM_OK ? 0 : 1;
     }

   EXAMPLE IN 3D (a force-driven square duct, walls on the y and z faces; prints
   max |u| 0.000423 against the series' centre value 0.000425)
     #include <stdio.h>
     #include <stdlib.h>
     #include "lbm.h"
     int main(void) {
         enum { NX = 4, NY = 24, NZ = 24 };
         lbm_grid3d g = lbm_default_grid3d();
         lbm_stats s;
         int k, t, st;
         g.work_bytes = lbm_work_bytes3d(NX, NY, NZ);
         g.work = malloc(g.work_bytes);
         st = lbm_attach3d(&g, NX, NY, NZ, NULL);
         g.collision = LBM_TRT;
         g.tau = 0.8;
         g.force[0] = 1e-6;
         for (k = 2; k < 6; ++k) g.face[k].kind = LBM_FACE_WALL;
         if (st == LBM_OK) st = lbm_init_uniform3d(&g, 1, 0, 0, 0);
         for (t = 0; t < 5000 && st == LBM_OK; ++t) st = lbm_step3d(&g);
         if (st == LBM_OK) st = lbm_get_stats3d(&g, &s);
         if (st == LBM_OK) printf("max |u| %g (series: %g)\n", s.u_max, 0.0737 * 1e-6 * NY * NY / s.nu);
         else fprintf(stderr, "%s\n", lbm_status_message(st));
         free(g.work);
         return st == LBM_OK ? 0 : 1;
     }

   THE LATTICE AND THE COLLISION
   Lattice units: dx = dt = 1, c_s^2 = 1/3, kinematic viscosity
   nu = c_s^2 (tau - 1/2), pressure p = c_s^2 rho. The populations f_i(x, t)
   move with the velocities
       i    0   1   2   3   4   5   6   7   8
       c_i (0,0)(1,0)(0,1)(-1,0)(0,-1)(1,1)(-1,1)(-1,-1)(1,-1)
       w_i 4/9 1/9 1/9 1/9  1/9  1/36 1/36 1/36  1/36
   and obey the lattice Boltzmann equation with a body force F (a force density)
       f_i(x + c_i, t + 1) = f_i + Omega_i(f) + (1 - omega_k/2) S_i        (Krueger 6.14)
       f_i^eq = w_i rho (1 + 3 c_i.u + (9/2)(c_i.u)^2 - (3/2) u.u)           (3.54)
       S_i    = w_i [3 (c_i - u) + 9 (c_i.u) c_i] . F       (Guo et al. 2002, Krueger 6.25)
       rho = sum_i f_i,   rho u = sum_i c_i f_i + F/2        (Guo's half-force correction)
   Collision Omega_i (lbm_grid.collision):
     LBM_BGK  Omega_i = -omega (f_i - f_i^eq), omega = 1/tau.
     LBM_TRT  two relaxation times (Ginzburg 2008, Krueger 10.7.2): the even part
              f_i^+ = (f_i + f_-i)/2 relaxes with omega+ = 1/tau (sets nu), the odd
              part f_i^- with omega- given by the magic parameter
              Lambda = (tau+ - 1/2)(tau- - 1/2) (lbm_grid.magic, default 1/4).
              Why TRT: with Lambda fixed, the steady solution depends on tau only
              through nu, so half-way bounce-back walls sit at the same place for
              every viscosity (BGK's wall moves with tau; Lambda = 3/16 puts a
              Poiseuille wall exactly half-way). Near tau = 1/2 neither is
              stable in general: on a uniform flow at U = 0.2 with a broadband
              perturbation, tau = 1/2 + 1e-6, BGK fails while TRT (Lambda = 1/4)
              runs 3000 steps (tests/test_lbm.c), but on a Taylor-Green vortex
              advected at Ma 0.17 TRT fails and BGK runs on
              (tests/test_extremes_mech.c); both return a status. The forcing
              term is split the same way: S^+ with (1 - omega+/2), S^- with
              (1 - omega-/2). BGK is run as TRT with omega- = omega+.

   THE STORAGE: ONE ARRAY, STREAMED IN PLACE (the AA pattern, Bailey et al. 2009)
   The state is the post-collision population f_i(x) of the last step, nine
   arrays (one per direction) in the work block, updated in place by fused
   stream-and-collide steps that alternate between two layouts of the same
   memory. After an even number of steps (and after lbm_init_*), f_i(x) sits
   in slot i of cell x: the natural order. An even step pulls f_i(x - c_i),
   collides and writes each new f_-i where it read f_i, so that in the odd
   layout f_i(x) sits at x + c_i, already streamed; an odd step reads and
   writes the nine slots of its own cell and restores the natural order.
   Either way an update reads nine values and writes nine back to the same
   places: no second grid, no write-allocate, 144 bytes per update in double
   (72 in float) against 216 for a two-grid pull with ordinary stores. A
   population that would stream into a non-fluid cell or out through a
   non-periodic edge stays in its own cell (in slot -i) in the odd layout,
   where bounce-back and the edge conditions look for it; so the odd layout
   depends on which cells are fluid-like (a byte per cell in the work block
   remembers which were) and on which edges are periodic. Read the state
   with lbm_populations and set it with lbm_init_* or lbm_set_populations
   (the raw arrays are not in natural order after an odd number of steps);
   to resume a saved run, give lbm_set_parity the parity lbm_get_parity
   gave, then set every cell's populations.
   Cell types changed by hand between steps are found by the next step,
   which moves the populations concerned to where the layout wants them
   (lbm_cover_cell and lbm_psm_map keep the layout themselves). Why AA and
   not the esoteric twist (Geier and Schoenherr 2017), which moves the same
   bytes with a single kernel: the AA layout is the natural one after every
   second step, and its odd step touches one cell only, so bounce-back and
   the edges stay local and rows split among threads without care; the
   esoteric twist spreads every cell over four and never returns to the
   natural order.

   THE WORK BLOCK
   The caller allocates one block of lbm_work_bytes(nx, ny) bytes (address
   aligned to a double) and hands it over in g.work / g.work_bytes;
   lbm_attach lays out in it, each array 64-byte aligned relative to the
   block: the nine population arrays (a pad of LBM__PAD bytes after each, so
   that the nine streams of a step start at different offsets of a 4 KiB page
   where power-of-two grids would alias them), three reals per cell in which
   a step keeps each partially covered cell's force and torque until it knows
   the step succeeded, a byte per cell (the fluid-like cells the layout was
   made for), a byte per row and 6 max(nx, ny) reals for the open edges: 97
   bytes per cell in double, 49 in float (a two-grid scheme: 168 and 84).
   Every call that reads the grid checks that the block is there and long
   enough (LBM_ERR_WORK_SIZE).

   BOUNDARIES
   - Cell types (lbm_grid.type, one unsigned char per cell, NULL: all fluid):
       LBM_FLUID        an ordinary fluid cell
       LBM_SOLID        a resting obstacle: half-way bounce-back, the wall lies
                        half-way between the solid and the fluid cell centres
                        (Krueger 5.3.3): f_-i(x, t+1) = f_i*(x, t)
       LBM_MOVING_WALL  bounce-back with the wall velocity u_w = lbm_grid.u_wall:
                        f_-i(x, t+1) = f_i*(x, t) - 6 w_i rho_w c_i.u_w (Krueger 5.26),
                        rho_w = lbm_grid.rho_wall (default 1; a constant, so that
                        the step stays local). One velocity per wall: label the
                        wall cells (lbm_grid.obstacle[c] = k, below) and give
                        obstacle_ux[k], obstacle_uy[k]; unlabelled moving cells
                        keep u_wall.
       LBM_POROUS       a fluid cell of a porous medium of permeability K: a
                        Brinkman-type drag F_d = -rho (nu/K) u added to Guo's force
                        (not partial bounce-back), with u solved implicitly,
                        u = (j + F/2)/(rho (1 + sigma/2)), sigma = nu/K =
                        lbm_grid.sigma[c] (or sigma_all), 0 <= sigma < 2. So
                        nu lap u - sigma u + F/rho = 0 (Brinkman) holds in the
                        porous region and Navier-Stokes beside it, one model;
                        Darcy's u = F K/(rho nu) deep inside. Porous cells take
                        the per-cell (unvectorised) path of the step.
       LBM_PARTIAL      a cell partly covered by a moving disk (set by lbm_psm_map
                        from the disks' geometry): the partially saturated method,
                        below.
     Any other value is refused: by lbm_check, and by lbm_step
     (LBM_ERR_BAD_CELL_TYPE, nothing written), which tests the type of every
     cell that is not plain fluid where it looks at it. The force the fluid
     exerts on all solid and moving-wall cells together, by momentum exchange
     (Krueger 11.2), is left in lbm_grid.wall_force after each step (the cells
     of interpolated bounce-back disks excepted: their force is the disks').
   - Obstacles one by one: an optional label per cell, lbm_grid.obstacle[c] = k in
     [0, n_obstacles) on the LBM_SOLID / LBM_MOVING_WALL cells of obstacle k, -1
     elsewhere. lbm_obstacle_forces() returns the force on every obstacle (and the
     torque about a point per obstacle) by the half-way bounce-back momentum
     exchange of Ladd (1994), wall-velocity term included,
         F_k = sum over links x -> x + c_i into obstacle k of
               c_i (2 f_i*(x) - 6 w_i rho_w c_i.u_w),
     from the current state: the momentum the next step exchanges, so with every
     wall cell labelled the F_k add up to the wall_force that step reports
     (without g.ibb: its disks' cells are not in wall_force). (Steady flows past staircase obstacles can keep a period-2 wiggle of ~1e-5
     relative in this force; average two consecutive steps.)
   - x and y are each periodic, or their two edges are boundary lines of fluid
     nodes: the columns x = 0 (lbm_grid.left) and x = nx - 1 (lbm_grid.right), or
     the rows y = 0 (lbm_grid.bottom) and y = ny - 1 (lbm_grid.top), not both
     pairs at once (non-periodic y edges need periodic x edges: no corners), with
     nx (ny) >= 3. Put rows (columns) of LBM_SOLID cells for walls. An edge's three
     unknown populations (coming from outside) are set by
       LBM_EDGE_VELOCITY  Zou-He (1997) with a given velocity: on x edges ux per
                          row from ux_profile[y] or ux, and uy; on y edges uy per
                          column from uy_profile[x] or uy, and ux (|normal u| < 1)
       LBM_EDGE_PRESSURE  Zou-He with a given density rho (pressure c_s^2 rho),
                          tangential velocity (uy on x edges, ux on y edges); a
                          y edge is run as the x edge of the transposed lattice
       LBM_EDGE_OUTFLOW   open outflow: the unknowns are copied from the
                          neighbouring column / row (zero normal gradient; next
                          to a solid cell, bounced back). It fixes no pressure level:
                          pair it with a pressure edge or a body force, not with
                          a velocity inlet alone (the density then drifts).
       LBM_EDGE_HALO      the edge column (row) is a ghost layer of a sub-grid
                          (SUB-GRIDS): never stepped, filled by lbm_halo_unpack;
                          pairs with an open edge or another halo edge, and open
                          edges may then lie on the other axis (the corners are
                          ghost cells).
     Zou-He here assumes no body force on the edge column (with F the edge
     velocity is off by F/(2 rho)). Corner nodes next to solid rows (columns)
     are treated like the others (Zou-He overrides what bounce-back gave).

   MASS BOOKKEEPING
   Every step adds to lbm_grid.outflow[0] / [1] the net mass that left through
   the left / right edge, to outflow_y[0] / [1] that through the bottom / top
   edge (what streamed out minus what the boundary condition let in); sources
   (lbm_add_mass, lbm_release, the part lbm_cover_cell hands on) add to
   lbm_grid.added, lbm_cover_cell's covered cells to lbm_grid.removed, so
       mass(t) = mass(0) + added - removed - outflow[0] - outflow[1]
                 - outflow_y[0] - outflow_y[1]
   holds to round-off (moving walls with a wall-normal velocity excepted).
   lbm_get_stats' mass is a compensated (Neumaier) sum over every population,
   exact to ~1 rounding of the total on any grid (a plain sum drifts ~1e-10
   relative over 1e7 populations). lbm_add_mass adds an amount dm at a cell as
   the rest equilibrium w_i dm (f_0 takes dm minus the sum of the other eight,
   so the nine increments sum to dm in the floating type): the added gas
   carries no momentum (it is released at rest; the cell's velocity drops by
   dm/rho), NOT the equilibrium at the local velocity. Collision conserves mass
   without the bias of the rounded weights (f_0^eq = rho - sum of the other
   eight), so a closed box keeps mass(0) + added to round-off (ACCURACY).

   SUB-GRIDS (domain decomposition: one grid split into blocks, e.g. over MPI ranks)
   A rank's sub-grid is its block of the global grid with one ghost layer on each
   side that faces another block (or, periodic with several blocks along the axis,
   the block across the wrap): nx = owned columns + ghost columns, that side's edge
   kind LBM_EDGE_HALO; the other sides keep the global grid's edges (periodic with a
   single block along the axis, open edges on the global boundary). The ghost cells
   carry the global grid's types, porous drags, labels and partial cells, and so do
   the edge profiles (ux_profile[y] per local row); the disks are given in the
   sub-grid's coordinates (global minus the block's origin, an integer shift, exact;
   the image nearest the block), and lbm_psm_map on the sub-grid then marks its owned
   and ghost cells with the serial map's types and fractions (tests/test_lbm_halo.c). Ghost cells are never stepped and count in no budget, force or statistic
   (lbm_get_stats, wall_force, lbm_obstacle_forces, the disks' forces), so every cell
   of the global grid is counted once, by its owner. Each step, on every rank:
       for each halo side s (LBM_HALO_LEFT .. TOP_RIGHT, lbm_halo_count(&g, s) > 0):
           lbm_halo_pack(&g, s, out[s], cap)  -> send to the neighbour across s
       receive in[s] from the neighbour across s (it packed its opposite side);
           lbm_halo_unpack(&g, s, in[s], lbm_halo_count(&g, s))
       lbm_step(&g)
   One exchange per step, up to 8 messages (4 faces, 4 corners): the populations
   f_i*(x) of the cells next to a cut whose x + c_i lies on the other side, 3 per
   face cell and 1 per corner, read and written wherever THE STORAGE keeps them (any
   parity). An owned cell's step then reads exactly the values the serial step reads
   (ghost cells of the right type and the populations streaming out of them), so the
   owned cells' populations equal the serial grid's to the last bit: collision,
   forcing, walls and moving walls, porous and partial cells, the open edges. Sums
   over cells are taken per rank: the global outflow[k] (outflow_y), added, removed,
   wall_force, lbm_obstacle_forces and each disk's force are the sums over ranks of
   each rank's values, and the global mass the sum of each rank's lbm_get_stats mass
   (MASS BOOKKEEPING holds for these sums, not per rank, since gas crosses the cuts);
   equal to the serial numbers to round-off of the summation order, not bitwise.
   Sources (lbm_add_mass, lbm_release) belong on owned cells: a ghost cell's gas is
   overwritten by the next exchange. Initialise every cell, ghosts included, as the
   serial grid is (or exchange first). lbm_moments of a ghost cell means nothing.

   MOVING DISKS: PARTIALLY SATURATED METHOD (Noble and Torczynski 1998)
   lbm_psm_map() computes, for every cell, the fraction eps of its unit square
   covered by a disk (exact 0 / 1 away from the rim; on it, with g.psm_area =
   LBM_PSM_AREA_SAMPLED, the default, 8 x 8 sub-samples: a cell's fraction off
   by up to ~3/64, the fractions of a disk summing to pi R^2 within 1 % at
   R = 2 cells, 1e-3 at R = 4 and beyond; with LBM_PSM_AREA_EXACT the area of
   the disk-cell intersection in closed form, from the area of the disk in
   each corner's quadrant, to ~1e-15) and marks those cells
   LBM_PARTIAL. It clears the previous marks in one pass over the grid, then
   visits only each disk's bounding box: the sub-centres inside a cell are an
   interval per sub-row, so one square root per sub-row of a row of cells,
   shared by the row's cells. lbm_psm_update gives the same bits recomputing
   only the cells reached by the disks that moved since its last call (where
   they were and where they are) and the cells whose type the host changed;
   sampled, a disk counts as moved once it has gone farther than the gap
   between its circle and the nearest sub-cell centre (capped at 1/16 of a
   cell), within which no count of sub-centres can change; a disk that went
   past it by less than a cell has recomputed only the cells holding a sub-centre
   that changed sides of its circle (or lies within rounding of it), and one whose
   move changed no sub-centre's side recomputes nothing and keeps the centre it is
   compared with (a short move tests only the 12 sub-centres nearest the circle,
   while it is shorter than the distance to every other one; past that, the sub-rows
   told clear by a gap per group of them, the others by their crossings). Its block
   (the caller's, lbm_psm_track_bytes(nx, ny, n)) keeps the disks' last centres and
   radii, 40 gaps and 12 nearest sub-centres per disk, the type of every cell and a
   bit per cell (tests/lbm_track.h: random moves against lbm_psm_map, bit for bit). The collision of a partial cell is
       f_i <- f_i + (1 - B) [BGK/TRT collision with Guo's force] + B Omega_i^s,
       Omega_i^s = f_-i - f_-i^eq(rho, u) + f_i^eq(rho, u_s) - f_i,
       B = eps (tau - 1/2) / ((1 - eps) + (tau - 1/2))   (g.psm_weight = LBM_PSM_B_TAU,
                                                          the default), or
       B = eps                                           (LBM_PSM_B_EPS),
   Noble and Torczynski's two forms, u_s = v + omega x (x - X) the disk's
   velocity at the cell centre. The disk
   receives F = -sum_cells B sum_i Omega_i^s c_i and the torque of those cell
   forces about its centre (lbm_disks.fx, fy, torque, written by a step that
   succeeds), so fluid + disks conserve momentum exactly (the host integrates
   the disks; tests/test_lbm.c settles one). The PSM conserves the mass of
   every cell. Accuracy (tests/test_lbm.c: the drag K = g L^2 / (mu U) of a
   square array of disks at solid fraction 0.05, TRT, tau = 1, U the
   superficial velocity, against Sangani and Acrivos 1982): -17.4 %, -5.1 %,
   -2.3 % at R = 2, 4, 6 cells, from below, observed order 1.8 and 1.9:
   second order; resolve a disk by ~8 cells across or more for a few per
   cent. The other options, same array, tau = 1, mean over three positions
   of the disk on the lattice (spread): LBM_PSM_AREA_EXACT moves the drag by
   less than 0.6 % of itself (-17.2 % (0.55 %) at R = 2, -5.1 % at R = 4,
   against -17.1 % (0.75 %) and -5.2 % sampled); LBM_PSM_B_EPS is closer at
   tau = 1, -7.9 % (4.7 %), -2.2 % (2.7 %), -0.4 % (1.9 %) at R = 2, 3, 4,
   but depends far more on where the disk sits and on tau (R = 4: +7.7 %,
   +2.7 %, -4.0 % at tau = 0.6, 0.8, 1.5, where B_TAU gives -3.0 %, -4.2 %,
   -7.3 %). The velocity lbm_moments() reports in
   LBM_PARTIAL cells ignores the solid term.

   COUPLING PARTICLES AND GAS
   The neighbourhood of disk q (lbm_release, lbm_sample): the fluid-like
   cells (FLUID, POROUS, PARTIAL) whose centre lies within r_q + reach of the
   disk's centre (nearest periodic image), each weighted by its uncovered
   fraction 1 - eps (eps = psm_frac on LBM_PARTIAL cells, 0 elsewhere; fully
   covered cells weigh nothing and are left out); when there is none, the cell
   holding the centre, if fluid-like, with weight 1. lbm_release puts each
   disk's amount into its neighbourhood in proportion to the weights (so gas
   enters the pores and cracks next to the face it leaves from), in one
   lbm_add_mass; lbm_sample returns the weighted mean of rho - rho0 there (what
   a host turns into the concentration outside the particle). lbm_sample_keep
   samples as lbm_sample does and keeps each disk's cells and weights in a caller's
   block (lbm_hood_bytes), and lbm_release_kept releases into them as lbm_release
   would, to the bit, without walking them again, for the disks that have not moved
   while no lbm.h call changed types or fractions (the others it walks): a host that
   samples after the map and the step and releases before the disks move saves the
   release's walk. lbm_cover_cell
   turns a fluid cell solid (a wall advancing over it) and hands the cell's mass
   minus a part the host names to a fluid cell of its choice.

   INTERPOLATED BOUNCE-BACK (Bouzidi, Firdaouss and Lallemand 2001)
   Disks drawn as LBM_SOLID cells (the cells whose centre lies inside) with the
   wall placed where the circle really is on every link it cuts. lbm_ibb_map
   lists each link x_f -> x_f + c_i from a fluid-like cell into a disk with its
   wall fraction q = |x_w - x_f| / |c_i| in [0, 1], the exact ray-circle
   intersection (lbm_ibb_fraction), into a caller's struct-of-arrays lbm_ibb
   (cell, dir, q, disk, and 2 reals per link of scratch, cap entries >=
   lbm_ibb_capacity, a bound that holds wherever the disks move). With g.ibb set,
   each lbm_step first sets the population the half-way bounce-back of the step
   returns to x_f (it sits in the slot lbm__loc gives for f_i*(x_f), in either
   layout of THE STORAGE), f_i* post-collision, -i = the opposite of i, u_w the
   disk's surface velocity at x_w, rho the density of x_f:
     linear     q < 1/2:  f_-i(x_f, t+1) = 2q f_i*(x_f) + (1 - 2q) f_i*(x_f - c_i) - m_w
                q >= 1/2: f_-i(x_f, t+1) = (f_i*(x_f) - m_w) / (2q) + (2q - 1)/(2q) f_-i*(x_f)
     quadratic  q < 1/2:  q(1 + 2q) f_i*(x_f) + (1 - 4q^2) f_i*(x_f - c_i)
                          - q(1 - 2q) f_i*(x_f - 2c_i) - m_w
                q >= 1/2: (f_i*(x_f) - m_w) / (q(2q + 1)) + (2q - 1)/q f_-i*(x_f)
                          - (2q - 1)/(2q + 1) f_-i*(x_f - c_i)
     m_w = 2 w_i rho c_i.u_w / c_s^2 (Bouzidi's moving-wall term, weighted by the
     Lagrange weight of the reflected point when q >= 1/2),
   then steps; a failed step puts every changed population back, and a step whose
   links' forces and torques would sum beyond half the largest real (a wall speed
   far past the lattice's) is refused first (LBM_ERR_NON_FINITE). Where a node
   the formula needs (x_f - c_i, x_f - 2 c_i) is not fluid-like or lies beyond
   a non-periodic edge (a gap of one or two cells between walls), the quadratic
   falls back to the linear and the linear with q < 1/2 to half-way bounce-back
   (q >= 1/2 needs only x_f). q = 1/2 is half-way bounce-back exactly. Links may
   also be built by hand (any wall shape: tests/test_lbm_ibb.c puts flat walls
   and the outside of a circle in a list): each names a fluid-like cell, a
   direction into a cell that is not fluid-like, q and a disk of b.disks (whose
   velocity, spin and centre give u_w and the torque's arm).
   Force: the step writes each disk's fx, fy, torque (in b.disks) from the
   momentum it exchanged, made Galilean invariant as by Wen et al. (2014), of
   the populations relative to the rest state w_i rho0:
       F = sum over its links of (c_i - u_w) (f_i*(x_f) - w_i rho0)
                                 + (c_i + u_w) (f_-i(x_f, t+1) - w_i rho0),
   the momentum of each population measured in the frame of the wall (with u_w
   = 0, Ladd's c_i (f_i* + f_-i) less 2 w_i rho0 c_i); the torque of each link
   about the centre at x_w. rho0 is the grid's reference density g.rho_wall
   (default 1: set it to the density of the gas at rest). The rest state's
   share, 2 rho0 sum w_i c_i (and its torque, with the arm x_f - X since c_i
   x c_i = 0), is zero on any closed set of links, so a free disk's force is
   that of the whole populations to round-off; but a disk that touches a wall
   or another disk has no links in the contact, and the whole populations
   would push it into the contact by rho c_s^2 times the contact's width (fy =
   -1.83 = -1.37/3 x 4 cells for R = 4.5 flush on a wall in gas at rest at rho
   = 1.37, tests/test_lbm_ibb.c: the pressure of a gas that the lattice cannot
   put between the two). Measured from rho0, a uniform gas at rest gives no
   force on any disk, touching or not; what is left in a contact is (rho -
   rho0) c_s^2 times its width. A constant rho0 keeps the pressure gradient's
   share of the drag (taking each link's own density instead would drop it)
   and the step local. g.wall_force holds the walls alone (the solid cells
   that are not the links' disk cells: the half-way terms lbm_step gives the
   links' cells are taken back out), as with the PSM, where the disks are not
   solid cells; lbm_obstacle_forces takes a labelled disk cell as any solid
   cell (the half-way sum on the current populations): read a disk's force
   from b.disks. On a periodic axis each link is measured from the image of
   the disk that holds its solid cell (disks may be wider than half the
   period). A hand-built list must
   not name a link twice or a link into an LBM_MOVING_WALL cell (lbm_check does
   not look for either: the first counts the link's mass and force twice, the
   second adds the wall's term on top of the disk's).
   Moving disks: call lbm_ibb_map before every step with the new positions. A
   fluid cell the disk now covers becomes LBM_SOLID (its mass leaves the fluid);
   a cell the disk leaves becomes LBM_FLUID, refilled with f^eq at the mean
   density of its fluid-like neighbours and the disk's surface velocity there
   (the equilibrium refill of Lallemand and Luo 2003; their extrapolation is not
   used: it can overshoot next to a second wall). The momentum the covered and
   refilled cells carry is not added to the disk's force (it cancels to leading
   order between the front and the back of a translating disk).
   Mass: the interpolation is not conservative (the population returned is not
   the one that left) and covering and refilling change the fluid's mass. Each
   step adds sum over links of (f_-i(x_f, t+1) - f_i*(x_f)) to g.ibb_mass and
   lbm_ibb_map adds the refills and subtracts the covered cells, so that
       mass(t) = mass(0) + added - removed - outflows + ibb_mass
   (MASS BOOKKEEPING) still holds to round-off.
   Accuracy (tests/test_lbm_ibb.c, examples/drag_array.c): plane Couette with
   walls at any q and a moving wall exact to round-off (linear and quadratic);
   plane Poiseuille second order (TRT, Lambda = 1/4: L2 error 4.0e-3 at 16
   cells with q = 0.3 and 0.8); circular Couette second order, torque within
   0.4 % at R = 10; the square array at solid fraction 0.2, R = 8: K within 2 %
   of Sangani and Acrivos over 16 positions of the centre, spread 0.5 %;
   Schaefer-Turek 2D-1 at D = 10 cells C_D 5.68; a disk moving through fluid
   at rest and the same disk fixed in a moving fluid: drag equal to 3e-4.

   THE FAST KERNEL
   Runs of plain fluid cells whose eight neighbours are fluid-like or resting
   walls (LBM_SOLID), with the same walls around each cell of the run, go
   through a branch-free kernel over blocks of 16 cells with restrict pointers
   and a fixed trip count, so that gcc -O2 vectorises it (SSE2: 2 doubles or
   4 floats); a resting wall only changes the pointer of its direction
   (bounce-back reads the cell's own opposite slot), and in the odd step every
   such cell reads its own slots, so whole rows run there. Without a body
   force a variant drops the forcing terms (~110 instead of ~130 flops per
   update). Results are bitwise those of the general path (same arithmetic;
   the zero terms dropped are exact zeros). Porous and partially covered cells
   whose eight neighbours all carry fluid gather their populations directly;
   only cells next to moving walls, partial or porous cells next to walls,
   and cells on an edge take the general per-direction path.

   STABILITY AND FAILED STEPS
   tau <= 1/2 (zero or negative viscosity) is refused (LBM_ERR_BAD_TAU). A step
   in which some fluid cell gathers a density <= 0 fails with LBM_ERR_UNSTABLE;
   one whose result would not be finite with LBM_ERR_NON_FINITE: the per-cell
   paths (edges, walls, porous and partial cells) test the sum of all nine new
   populations, the fast kernel the density, the velocity and the new rest
   population f_0, which carries the sums of the equilibrium and forcing terms
   (so a state whose densities come within a factor ~2 of the largest
   lbm_real could overflow there without a status; such states never take the
   written-at-once path below). The disks' positions, velocities and spins,
   the edges' velocities as they are used and the new budgets are tested too.
   A failed step leaves the populations (as lbm_populations reads them), the
   budgets, steps and the disks' forces as they were; it may have brought
   the block's layout up to date with the present cell types and edges first,
   which moves bytes but no value. Updating in place, a step may write only once it
   knows it succeeds, and it knows that without a second pass over the
   populations in the common case:
   - the cell types, drags, partial cells' owners and fractions, labels,
     edges and disks are checked first (one pass over the type bytes);
   - every successful step also returns the range [lo, hi] of the populations
     it wrote (a vector min and max per population, no memory traffic), and
     the calls that change populations between steps widen it. If lo > 0 and
     lo, hi, the force, the disks' speeds and tau keep every intermediate
     far from overflow, no cell whose nine sources are stored values (from
     fluid-like cells or resting walls) can fail: positive populations sum to
     rho > 0 and give |u| <= 1 + |F|/(2 rho). Only the cells that add terms of
     their own (edges, cells next to a moving wall) are then computed once
     without writing, before the step writes;
   - otherwise (a population <= 0 or huge somewhere, or the range unknown) the
     step is first computed in full without writing (a read of the
     populations and the flops of a step, on one thread), then written.
   Accuracy needs a small Mach number Ma = max|u|/c_s (errors ~ Ma^2; keep
   Ma < ~0.1-0.3), reported by lbm_get_stats() with tau and nu.

   THREADS
   Compiled with -fopenmp, lbm_step, lbm_psm_map and lbm_psm_update share
   their rows among the threads (OMP_NUM_THREADS); without it nothing changes
   and no pragma is seen. Results are bit-identical for any number of threads: every update
   reads and writes places that no other cell's update touches, the sums in
   floating point (outflow, wall force, disk forces and torques) are taken in
   serial passes in the order of the cells, and the only parallel reductions
   are an OR of flags and the min / max of the range written (exact in any
   order).

   ACCURACY (measured in tests/test_lbm.c)
   Poiseuille (Guo force, bounce-back, H = 8 to 64): L2 error second order
   (observed 2.00); BGK's depends on tau, TRT's (Lambda = 1/4) does not,
   Lambda = 3/16 is exact (8e-15). Taylor-Green decay at N = 96: viscosity
   within 4.1e-4 (relative) of (tau - 1/2)/3. Couette with a moving wall:
   exact to 3e-14. Pressure-driven channel (Zou-He density edges, H = 16,
   TRT): the local gradient is the imposed one to 2e-5, the profile's L2
   error against Poiseuille 0.63 % (TRT with Lambda = 3/16 is exact only for
   force-driven flow). Brinkman channel: second order (observed 1.99). y
   edges: the channel run along y equals the x channel transposed to 9e-13
   of u_max. Couette with two walls at -U and +U (labels): exact to 2e-15;
   the shear force on each wall rho nu 2U/H per length to 1e-6. A closed box
   with sources keeps mass(0) + added to 5e-16 (relative) over 2000 steps.
   Fixed obstacles (staircase bounce-back disk, TRT, lbm_obstacle_forces):
   Schaefer-Turek 2D-1 (Re = 20, reference c_D = 5.57953523384, c_L =
   0.010618948146) with D = 10 cells and U_mean = 0.05: c_D = 5.762
   (+3.3 %), c_L = 0.014. Square array of staircase disks (solid fraction
   0.05, tau = 1, K = g L^2 / (mu U)) against Sangani and Acrivos: -3.7 %,
   +0.5 %, +0.6 % at R = 2, 4, 6 cells (a staircase's area is not pi R^2,
   and depends on where the disk sits on the lattice).

   UNITS
   With a physical cell size dx [m] and time step dt [s]:
       tau = 1/2 + 3 nu dt / dx^2      (lbm_tau_from_nu; inverse lbm_nu_from_tau)
       dt  = (tau - 1/2) dx^2 / (3 nu) (lbm_dt_from_tau)
       u_lattice = u dt/dx,  a_lattice = a dt^2/dx, F_lattice = F dt^2/(rho0 dx)
       with the lattice density rho = rho_physical / rho0.
   lbm_units_check(nu, dx, dt, u_max, mach_max, &units) reports the numbers
   that decide stability and accuracy before anything runs: tau, the lattice
   velocity of the scene's largest speed u_max and its Mach number
   u_lattice / c_s (c_s = 1/sqrt 3), and refuses a tau <= 1/2
   (LBM_ERR_BAD_TAU) or a Mach number above mach_max (LBM_ERR_MACH; errors
   grow as Ma^2, and tests/test_extremes_mech.c shows 1% + Ma^2/2 on a
   Taylor-Green vortex up to Ma 1).

   THE 3D GAS (D3Q19: lbm_grid3d, the calls ending in 3d)
   The same lattice Boltzmann equation, collision (BGK, TRT with the magic
   parameter Lambda = (tau+ - 1/2)(tau- - 1/2), lbm_grid3d.magic, default 1/4)
   and Guo forcing as in 2D (THE LATTICE AND THE COLLISION: the equations hold
   as written, with the 3D c_i, w_i), c_s^2 = 1/3, nu = (tau - 1/2)/3, on the
   19 velocities (Krueger et al. 2017, ch. 3; pairs i, i + 1 = -i):
       i    0        1,2        3,4        5,6        7,8         9,10
       c_i (0,0,0) (+-1,0,0) (0,+-1,0) (0,0,+-1) +-(1,1,0)  +-(1,-1,0)
       i    11,12      13,14      15,16      17,18
       c_i +-(1,0,1) +-(1,0,-1) +-(0,1,1) +-(0,1,-1)
       w_0 = 1/3, w_1..6 = 1/18, w_7..18 = 1/36.
   The rest population takes minus the sum of the other eighteen's changes,
   so a collision conserves mass to the rounding of the additions.
   Storage: one set of 19 arrays (struct of arrays, cell c = x + nx (y + ny
   z)), each followed by LBM__PAD3 = 192 bytes so that the 19 streams of a step
   fall on different offsets of a 4 KiB page, streamed in place with the AA
   pattern of THE STORAGE: after an even number of steps (and after
   lbm_init_*3d) f_i(x) sits in array i at x; an even step pulls f_i(x - c_i),
   collides and writes each new f_-i where it read f_i, so that in the odd
   layout f_i(x) sits in array -i at x + c_i (in array i at x where x + c_i is
   solid or beyond a face that is not periodic); an odd step reads and writes
   the 19 places of its own cell and restores the natural order. A byte per
   cell remembers which cells the layout takes as fluid-like (a cell a host
   turns solid or fluid between steps has its populations and its neighbours'
   moved by the next step; a face pair switched between periodic and not, the
   populations that cross it). Read and set the state with lbm_populations3d,
   lbm_set_populations3d, lbm_init_*3d (the raw arrays are not in natural order
   after an odd number of steps); inside the header every access to a cell's
   populations goes through lbm__at3d(g, c, i). The results are those of a
   two-set pull to the last bit (tests/lbm_inplace3d.h against the two-set
   step in tests/lbm_ref3d.h: every population, budget and sphere force over
   many steps of every feature, double and float, 1 and 2 threads). Failed
   steps: as in 2D (STABILITY AND FAILED STEPS), a step writes only once it
   knows it succeeds: every successful step returns the range [lo, hi] of the
   populations it wrote (the calls that write between steps widen it), and
   when it shows that no cell gathering stored values can fail, only the cells
   next to a moving wall face (which add terms of their own) are computed once
   without writing before the step writes; otherwise every cell is. The wall
   force, the outflow faces' budget and the spheres' forces are summed from
   the state before the step in serial passes in the order of the cells (the
   cells beside a solid cell or a face, the partial cells), so that they are
   bitwise those of a serial sweep for any number of threads. Work block: 19
   reals per cell, a byte per cell, a byte per row of x and 5 reals per cell of
   each face (what an outflow face's cells pull from inside, gathered before
   the step, since the step overwrites it in place): 152 bytes per cell in
   double (76 in float) plus 1, and the faces' part (about 157 B per cell at
   64^3). A cell update reads 19 reals and writes 19 to the same places: 304
   bytes in double (152 in float), no write-allocate.
   Fast kernel: a row of x whose cells and eight neighbour rows (y +- 1,
   z +- 1, wrapped by a periodic axis) are all LBM_FLUID, or whose missing
   neighbour rows lie beyond wall faces at rest, runs its cells 1 .. nx - 2
   through a branch-free kernel over blocks of 8 cells, one restrict pointer
   per population (where the cell's f_i is read and its new f_-i written),
   which gcc -O2 vectorises (SSE2), and its two end cells, when x is
   periodic, through the same kernel one cell at a time with the wrapped
   sources; a direction coming from beyond a resting wall face points at the
   cell's own array -i (bounce-back by pointer alone; its momentum is summed
   per direction). In the other rows off the non-periodic y and z faces, the
   LBM_FLUID cells whose 26 neighbours are fluid-like (even step) or all
   LBM_FLUID cells off the non-periodic x faces (odd step: every cell reads
   its own places, bounce-back included) run through the same kernel in runs.
   Every other cell (partial cells, cells next to a solid cell in the even
   step, cells on a moving or outflow face or on a non-periodic x face) takes
   the general path, which streams direction by direction (at plain offsets
   off the faces). Both do the same arithmetic (bitwise the same results,
   tests/test_lbm3d.c; unless the compiler contracts multiply-adds
   differently in the two). bench/bench_lbm3d.c measures them; callgrind
   counts over steps of a 32^3 box (gcc 12 -O2, BGK): ~520 instructions per
   cell update periodic or with four resting wall faces, ~790 with a solid
   cell in every row of x, ~1800 where every cell takes the general path.
   Threads: compiled with -fopenmp, lbm_step3d shares its rows among the
   threads and lbm_psm_map3d its layers of z (bands, each taking the spheres
   in their order); bit-identical for any number of threads (tests/
   test_lbm_omp.c), as THREADS says for 2D.
   Faces (g.face[0..5]: x = 0, x = nx - 1, y = 0, y = ny - 1, z = 0,
   z = nz - 1): LBM_FACE_PERIODIC with the opposite face (both or neither,
   else LBM_ERR_BAD_EDGE), or LBM_FACE_WALL: a half-way bounce-back wall half
   a cell beyond the boundary cells (a duct of N cells across is N wide),
   moving with the face's velocity u (tangential: a normal part adds or
   removes mass), f_i(x, t+1) = f_-i*(x, t) + 6 w_i rho_w c_i.u (rho_w =
   g.rho_wall, default 1); where a direction crosses two wall faces at an
   edge of the box, the x face, then y, gives the velocity. Or
   LBM_FACE_OUTFLOW (open, zero normal gradient, as the 2D LBM_EDGE_OUTFLOW):
   a population coming in from beyond the face takes the value the cell one
   layer inside receives in the same direction, f_i(x, t+1) = f_i*(x - n -
   c_i, t) (n the outer normal; bounced back where that cell is solid or the
   direction also crosses another non-periodic face); the face's outflow,
   what streamed out minus what came in, goes to g.outflow[face]. It fixes
   no pressure level: pair it with a force or a wall, and expect the density
   to drift. Cell types:
   LBM_FLUID, LBM_SOLID (resting half-way bounce-back), LBM_PARTIAL (below);
   LBM_MOVING_WALL and LBM_POROUS are refused in 3D (LBM_ERR_BAD_CELL_TYPE).
   g.wall_force: the momentum the last step gave the solid cells and wall
   faces together (Ladd's exchange, in double).
   Spheres (lbm_spheres3d; PSM as in MOVING DISKS, Noble and Torczynski 1998,
   the same blend f_i <- f_i + (1 - B) Omega_i + B Omega_i^s, B_TAU or B_EPS
   by g.psm_weight, u_s = v + w x (x - X) at the cell centre): lbm_psm_map3d
   gives each cell the fraction eps of its unit cube inside a sphere (0 or 1
   where the cube lies wholly outside or inside; on the surface 8 x 8 x 8
   sub-cell centres: a sphere's fractions sum to 4/3 pi a^3 within 4e-4 at
   a = 3.7 cells), marks it LBM_PARTIAL with its sphere, and the step writes
   each sphere's force F = -sum_cells B sum_i Omega_i^s c_i and its torque
   sum (x - X) x F_cell (nearest periodic image), summed in a pass over the
   partial cells after the step succeeded. Accuracy (tests/test_lbm3d.c): a
   fixed sphere in a simple cubic periodic array at solid fraction 0.125,
   TRT, tau = 1, body force driven, K = F/(6 pi mu a U), U superficial,
   against Zick and Homsy (1982, Table 2: K = 4.292): -19.1 % at a = 3.7
   cells, -8.2 % at a = 6.2 (from below, observed order 1.7; Richardson's
   extrapolation -2 %); the momentum balance sphere force = body force on
   the fluid part to 1e-7; a sphere at rest in gas at rest feels no force;
   a sphere of a = 3 cells spinning in a periodic box of 16 cells: torque
   0.79 of Stokes' -8 pi mu a^3 w (0.94 at a = 5 in a box of 24, measured
   apart), the other torque components 1e-3 of it, no force.
   Mass: lbm_add_mass3d adds dm as the rest equilibrium w_i dm (to
   g.added), lbm_cover_cell3d's covered cells go to g.removed, so mass(t) =
   mass(0) + added - removed - sum of g.outflow[0..5] to round-off (walls
   moving tangentially, solid cells and spheres conserve it);
   lbm_get_stats3d's mass is compensated as in 2D.
   Coupling (as COUPLING PARTICLES AND GAS in 2D, spheres for disks): the
   neighbourhood of sphere q is the fluid-like cells whose centre lies
   within r_q + reach of its centre (nearest image), weighted 1 - eps (fully
   covered cells left out; none: the cell at the centre, weight 1).
   lbm_release3d spreads each sphere's amount over it in proportion to the
   weights (one lbm_add_mass3d), lbm_sample3d returns the weighted mean of
   rho - rho0 there, lbm_cover_cell3d turns a fluid cell solid and hands its
   mass minus a part the host names to a fluid cell of its choice
   (examples/crush3d_fluid.c uses all three).
   Accuracy (tests/test_lbm3d.c): square duct (TRT, Lambda 1/4, walls on
   four faces) against the series solution, L2 error 5.9e-3, 1.7e-3,
   4.4e-4 at N = 8, 16, 32 (order 1.8, 1.9), the flow rate within 1.5e-3 at
   N = 32; the duct of solid cells and along y or z the same to 1e-10; plane
   Couette exact to 1e-12; the 3D Taylor-Green vortex at Re ~ 0.3: viscosity
   within 6.5e-3 at N = 32, 2.6e-2 at N = 16 (BGK, tau 0.8; second order), the
   same vortex advected at 0.05 within 3e-3 of it at rest.
   Not in 3D: velocity and pressure faces (Zou-He), porous and
   moving-wall cells, labelled obstacles, interpolated bounce-back.

   NOT IN THIS HEADER: open edges on x and y at once (corners), interpolated
   bounce-back on a sub-grid with halo edges (refused), Zou-He with a body
   force on the edge, a moving disk's fresh-fluid / covered-fluid mass handling
   in the PSM (the PSM conserves the fluid mass of the cells; a disk's own
   volume is not counted), interpolated bounce-back of shapes other than disks
   (hand-built link lists excepted), the 3D items listed under THE 3D GAS.

   LICENCE: MIT, full text at the end of this file.
*/
#ifndef LBM_H
#define LBM_H

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define LBM_VERSION_MAJOR 0
#define LBM_VERSION_MINOR 2

#ifndef LBM_REAL
#define LBM_REAL double
#endif
#ifndef LBM_FN
#define LBM_FN static inline
#endif
#if defined(__cplusplus)
#define LBM__RESTRICT __restrict
#else
#define LBM__RESTRICT restrict
#endif
/* OpenMP pragmas only when compiled with -fopenmp (no unknown-pragma warnings otherwise) */
#if defined(_OPENMP)
#include <omp.h>
#define LBM__OMP(...) _Pragma(#__VA_ARGS__)
#else
#define LBM__OMP(...)
#endif

typedef LBM_REAL lbm_real;

/* ---- types ------------------------------------------------------------------------- */

#define LBM__STATUS_LIST(X)                                                                  \
    X(LBM_OK, 0, "ok")                                                                       \
    X(LBM_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, bad size, a density <= 0, a cell index out of range or not a fluid cell, an obstacle label out of range, a population index out of range)") \
    X(LBM_ERR_BAD_TAU, -2, "tau <= 1/2 (zero or negative viscosity), TRT magic parameter <= 0, or not finite; nothing was changed") \
    X(LBM_ERR_UNSTABLE, -3, "the step met a density <= 0 (the flow is unstable: lower the velocity, raise tau, or use LBM_TRT); the state is as before the step") \
    X(LBM_ERR_NON_FINITE, -4, "a population, density, velocity, force, position, amount or budget is NaN or infinite, or would become so; the state is as before the call") \
    X(LBM_ERR_BAD_CELL_TYPE, -5, "a cell type is not LBM_FLUID, LBM_SOLID, LBM_MOVING_WALL, LBM_POROUS or LBM_PARTIAL, a porous drag coefficient is not in [0, 2), or an LBM_PARTIAL cell has no disk (owner out of range) or a fraction outside [0, 1]") \
    X(LBM_ERR_BAD_EDGE, -6, "bad edge: unknown kind, only one edge of a pair periodic, open edges on both x and y, nx or ny < 3 with a non-periodic edge, a non-positive edge density or a bad edge velocity, halo edges with interpolated bounce-back, or a halo side whose edges are not LBM_EDGE_HALO") \
    X(LBM_ERR_MACH, -7, "the scene's largest speed is above the Mach number asked for (lbm_units_check): take a smaller dt or a larger dx") \
    X(LBM_ERR_WORK_SIZE, -8, "work block missing or shorter than lbm_work_bytes() says")    \
    X(LBM_ERR_CAPACITY, -9, "a caller's list is shorter than the call needs (lbm_release: lbm_release_capacity, lbm_halo_pack: lbm_halo_count), or g.steps would pass LONG_MAX") \
    X(LBM_ERR_NO_FLUID, -10, "a disk that releases gas has no fluid cell within reach, nor a fluid cell at its centre; nothing was added")

enum {
#define LBM__ENUM(name, value, text) name = value,
    LBM__STATUS_LIST(LBM__ENUM)
#undef LBM__ENUM
    LBM__STATUS_END
};

/* cell types (LBM__N_TYPES: how many; every value from it on is refused) */
enum { LBM_FLUID = 0, LBM_SOLID = 1, LBM_MOVING_WALL = 2, LBM_POROUS = 3, LBM_PARTIAL = 4, LBM__N_TYPES = 5 };
/* collision operators */
enum { LBM_BGK = 0, LBM_TRT = 1 };
/* the partially saturated method: how lbm_psm_map takes a cell's solid fraction
   (lbm_grid.psm_area), and Noble and Torczynski's weighting B(eps) (lbm_grid.psm_weight) */
enum { LBM_PSM_AREA_SAMPLED = 0, LBM_PSM_AREA_EXACT = 1 };
enum { LBM_PSM_B_TAU = 0, LBM_PSM_B_EPS = 1 };
/* kinds of edge (x and y); LBM_EDGE_HALO: the edge column (row) is a ghost layer (SUB-GRIDS) */
enum { LBM_EDGE_PERIODIC = 0, LBM_EDGE_VELOCITY = 1, LBM_EDGE_PRESSURE = 2, LBM_EDGE_OUTFLOW = 3, LBM_EDGE_HALO = 4 };
/* the sides of a sub-grid across which lbm_halo_pack / lbm_halo_unpack exchange: four faces
   and four corners */
enum { LBM_HALO_LEFT = 0, LBM_HALO_RIGHT = 1, LBM_HALO_BOTTOM = 2, LBM_HALO_TOP = 3, LBM_HALO_BOTTOM_LEFT = 4,
       LBM_HALO_BOTTOM_RIGHT = 5, LBM_HALO_TOP_LEFT = 6, LBM_HALO_TOP_RIGHT = 7, LBM_HALO_SIDES = 8 };

#define LBM_CS2 (1.0 / 3.0) /* c_s^2 */

/* moving disks (lbm_psm_map, lbm_step, lbm_release, lbm_sample): plain arrays of n
   values each, lattice units, the centre of cell (i, j) at (i, j) */
typedef struct lbm_disks {
    int n;                              /* number of disks */
    const lbm_real *x, *y, *r;          /* centres and radii */
    const lbm_real *vx, *vy, *omega;    /* velocities and spins (NULL: 0) */
    lbm_real *fx, *fy, *torque;         /* out: hydrodynamic force and torque on each disk in
                                           the last successful step (lbm_step) */
} lbm_disks;

typedef struct lbm_edge {
    int kind;                     /* LBM_EDGE_* */
    lbm_real rho;                 /* PRESSURE: density on the edge column */
    lbm_real ux, uy;              /* VELOCITY: velocity; PRESSURE: the tangential one */
    const lbm_real *ux_profile;   /* VELOCITY, x edges: ux per row y (ny values); NULL: ux */
    const lbm_real *uy_profile;   /* VELOCITY, y edges: uy per column x (nx values); NULL: uy */
} lbm_edge;

/* Interpolated bounce-back links (lbm_ibb_map, lbm_step): the links from fluid cells into
   disks drawn as LBM_SOLID cells, struct-of-arrays, cap entries each (caller's arrays,
   lbm_ibb_capacity(g, d) long at least; save: 2 cap). */
typedef struct lbm_ibb {
    long n;                       /* links in use (set by lbm_ibb_map) */
    long cap;                     /* entries of cell, dir, q, disk (and 2 cap of save) */
    long *cell;                   /* per link: the fluid cell x_f */
    unsigned char *dir;           /* per link: the direction i (1..8), x_f + c_i inside the disk */
    lbm_real *q;                  /* per link: the wall fraction |x_w - x_f| / |c_i| in [0, 1] */
    int *disk;                    /* per link: the disk cut */
    lbm_real *save;               /* scratch: 2 per link (the step's undo and its new values) */
    int order;                    /* 1: linear Bouzidi (default), 2: quadratic */
    const lbm_disks *disks;       /* the disks (x, y, r, vx, vy, omega in; fx, fy, torque out:
                                     the momentum the last successful step exchanged) */
} lbm_ibb;

/* how the populations are stored (kept by the calls; not for the host to set) */
typedef struct lbm__store {
    int odd;                      /* 1: the odd layout of THE STORAGE (after an odd number of steps) */
    int xp, yp;                   /* the x and y periodicity the odd layout was made for */
    int mask_all;                 /* 1: the block's byte per cell marks every cell fluid-like */
    int cert;                     /* 1: every population of a fluid-like cell lies in [lo, hi] */
    double lo, hi;
    unsigned long maps;           /* lbm_attach and the calls that changed types or fractions,
                                     counted (what lbm_sample_keep's record holds for) */
} lbm__store;

typedef struct lbm_grid {
    int nx, ny;                   /* cells; cell index c = x + nx y */
    void *work;                   /* the work block (caller's, lbm_work_bytes(nx, ny) bytes): holds
                                     the populations (lbm_populations reads them) */
    size_t work_bytes;            /* its length */
    const unsigned char *type;    /* LBM_FLUID / SOLID / MOVING_WALL / POROUS / PARTIAL; NULL: all fluid */
    const lbm_real *sigma;        /* LBM_POROUS cells: Brinkman drag nu/K per cell; NULL: sigma_all */
    lbm_real sigma_all;           /* drag nu/K of every porous cell when sigma is NULL, in [0, 2) */
    int collision;                /* LBM_BGK or LBM_TRT */
    lbm_real tau;                 /* relaxation time, > 1/2; nu = (tau - 1/2)/3 */
    lbm_real magic;               /* TRT Lambda (default 1/4; 3/16: exact Poiseuille walls) */
    lbm_real force[2];            /* body force density (Fx, Fy), Guo's scheme */
    lbm_real u_wall[2];           /* velocity of LBM_MOVING_WALL cells */
    lbm_real rho_wall;            /* the gas's reference density (default 1), > 0: rho_w of the
                                     moving-wall term and the rest state w_i rho_wall the
                                     interpolated links' force is measured from */
    lbm_edge left, right;         /* x = 0 and x = nx - 1 edges */
    lbm_edge bottom, top;         /* y = 0 and y = ny - 1 edges (default periodic; non-periodic
                                     y edges need periodic x edges) */
    /* labelled walls (optional): obstacles for lbm_obstacle_forces, one velocity per moving wall */
    const int *obstacle;          /* per cell: label k in [0, n_obstacles) of an LBM_SOLID or
                                     LBM_MOVING_WALL cell, -1 for none; NULL: no labels */
    int n_obstacles;              /* number of labels */
    const lbm_real *obstacle_ux, *obstacle_uy; /* per label: velocity of its LBM_MOVING_WALL cells
                                     (both NULL: u_wall for every moving wall cell) */
    /* partially saturated cells (LBM_PARTIAL), set by lbm_psm_map */
    const lbm_disks *disks;       /* the disks whose forces the step returns */
    const lbm_real *psm_frac;     /* solid fraction per cell, in [0, 1] */
    const int *psm_owner;         /* disk covering each LBM_PARTIAL cell */
    int psm_area;                 /* LBM_PSM_AREA_SAMPLED (default: 8 x 8 sub-cell centres) or
                                     LBM_PSM_AREA_EXACT (the disk-cell intersection's area) */
    int psm_weight;               /* LBM_PSM_B_TAU (default: B = eps (tau - 1/2) / ((1 - eps) +
                                     (tau - 1/2))) or LBM_PSM_B_EPS (B = eps) */
    /* budgets, in double, updated by successful calls only */
    double outflow[2];            /* net mass out through the left / right edge, cumulative */
    double outflow_y[2];          /* net mass out through the bottom / top edge, cumulative */
    double added;                 /* mass added by sources (lbm_add_mass, lbm_release,
                                     lbm_cover_cell's hand-on), cumulative */
    double removed;               /* mass of the cells lbm_cover_cell turned solid, cumulative */
    double wall_force[2];         /* force of the fluid on all solid cells but those of g.ibb's
                                     links, last step (per obstacle: lbm_obstacle_forces) */
    long steps;                   /* successful steps */
    lbm__store store;             /* set by lbm_attach, kept by every call that writes populations */
    /* interpolated bounce-back (INTERPOLATED BOUNCE-BACK): the links each step applies
       (NULL: none) and the mass they, and lbm_ibb_map's covered and refilled cells,
       created (> 0) or destroyed (< 0), cumulative */
    lbm_ibb *ibb;
    double ibb_mass;
} lbm_grid;

typedef struct lbm_stats {
    double mass;                  /* sum of f over fluid-like cells (compensated) */
    double rho_min, rho_max;      /* over fluid-like cells */
    double u_max;                 /* max |u| over fluid-like cells */
    double mach;                  /* u_max / c_s */
    double tau, nu;               /* relaxation time and viscosity (lattice units) */
} lbm_stats;

/* What decides a scene's stability and accuracy, from its physical numbers. */
typedef struct lbm_units {
    double tau;        /* 1/2 + 3 nu dt / dx^2 */
    double u_lattice;  /* u_max dt / dx */
    double mach;       /* u_lattice / c_s */
} lbm_units;

/* ---- small helpers ------------------------------------------------------------------ */

LBM_FN int lbm__finite(double v) { return v == v && v - v == 0; }
LBM_FN int lbm__finite_r(lbm_real v) { return lbm__finite((double)v); }

/* cell types and per-cell parameters */
LBM_FN int lbm__type(const lbm_grid *g, size_t c) { return g->type ? (int)g->type[c] : LBM_FLUID; }
/* cells that carry fluid: plain, porous and partially covered */
LBM_FN int lbm__fluidlike(int t) { return t == LBM_FLUID || t == LBM_POROUS || t == LBM_PARTIAL; }
LBM_FN int lbm__known_type(int t) { return t >= 0 && t < LBM__N_TYPES; }
LBM_FN lbm_real lbm__sigma(const lbm_grid *g, size_t c) { return g->sigma ? g->sigma[c] : g->sigma_all; }
LBM_FN int lbm__xperiodic(const lbm_grid *g) { return g->left.kind == LBM_EDGE_PERIODIC; }
LBM_FN int lbm__yperiodic(const lbm_grid *g) { return g->bottom.kind == LBM_EDGE_PERIODIC; }

/* ---- units (physical SI <-> lattice) --------------------------------------------------- */

LBM_FN double lbm_tau_from_nu(double nu, double dx, double dt) { return 0.5 + 3.0 * nu * dt / (dx * dx); }
LBM_FN double lbm_nu_from_tau(double tau, double dx, double dt) { return (tau - 0.5) * dx * dx / (3.0 * dt); }
LBM_FN double lbm_dt_from_tau(double nu, double dx, double tau) { return (tau - 0.5) * dx * dx / (3.0 * nu); }
LBM_FN double lbm_to_lattice_velocity(double u, double dx, double dt) { return u * dt / dx; }
LBM_FN double lbm_to_lattice_accel(double a, double dx, double dt) { return a * dt * dt / dx; }

/* Fills *out (when the arguments are valid) and checks it: LBM_ERR_BAD_TAU for
   tau <= 1/2, LBM_ERR_MACH for a Mach number above mach_max, LBM_OK else;
   LBM_ERR_INVALID_ARGUMENT (out untouched) for a non-positive or non-finite
   nu, dx, dt or mach_max, a negative or non-finite u_max, or a NULL out. */
LBM_FN int lbm_units_check(double nu, double dx, double dt, double u_max, double mach_max, lbm_units *out) {
    lbm_units u;
    if (!out || !(nu > 0) || !(dx > 0) || !(dt > 0) || !(mach_max > 0) || !(u_max >= 0) || !lbm__finite(nu) ||
        !lbm__finite(dx) || !lbm__finite(dt) || !lbm__finite(u_max) || !lbm__finite(mach_max))
        return LBM_ERR_INVALID_ARGUMENT;
    u.tau = lbm_tau_from_nu(nu, dx, dt);
    u.u_lattice = lbm_to_lattice_velocity(u_max, dx, dt);
    u.mach = u.u_lattice / sqrt(LBM_CS2);
    *out = u;
    if (!(u.tau > 0.5) || !lbm__finite(u.tau)) return LBM_ERR_BAD_TAU;
    if (!(u.mach <= mach_max)) return LBM_ERR_MACH;
    return LBM_OK;
}

/* ---- sizes ---------------------------------------------------------------------------- */

/* nx ny, or 0 when nx or ny is not positive or the grid is too large to index with a
   long cell number and to size in bytes (the work block's 12 reals per cell) */
LBM_FN size_t lbm_cells(int nx, int ny) {
    size_t n;
    if (nx <= 0 || ny <= 0) return 0;
    if ((size_t)nx > ((size_t)-1) / 32 / (size_t)ny) return 0;
    n = (size_t)nx * (size_t)ny;
    return n <= (size_t)LONG_MAX ? n : 0;
}

#define LBM__ALIGN 64 /* every array of the work block starts at a multiple of this */
#define LBM__PAD 448  /* bytes after each population array: 9 x 448 < 4096, so the nine streams
                         of a step start at nine different offsets of a 4 KiB page */
LBM_FN size_t lbm__round_up(size_t b) { return (b + (LBM__ALIGN - 1)) / LBM__ALIGN * LBM__ALIGN; }
/* bytes from one population array to the next (0: invalid grid) */
LBM_FN size_t lbm__stride(size_t n) { return n ? lbm__round_up(n * sizeof(lbm_real)) + LBM__PAD : 0; }

/* The parts of the work block, in this order: the nine population arrays, the partially
   covered cells' force x, force y and torque (a real per cell each), the fluid-like byte
   per cell of the layout, a byte per row, and 3 reals per cell of two open edges. */
enum { LBM__P_POP = 0, LBM__P_PSM = 9, LBM__P_MASK = 12, LBM__P_ROWS = 13, LBM__P_EDGE = 14, LBM__P_END = 15 };
/* Byte offset of part k of the work block (k = LBM__P_END: its length); 0 for an invalid
   grid or a length beyond size_t. */
LBM_FN size_t lbm__part(int nx, int ny, int k) {
    size_t n = lbm_cells(nx, ny), m = (size_t)(nx > ny ? nx : ny), o = 0, len;
    int i;
    if (n == 0 || m > ((size_t)-1) / 64 / sizeof(lbm_real)) return 0;
    /* lbm_cells keeps n sizeof(lbm_real) below SIZE_MAX / 4: no single part wraps */
    for (i = 0; i < k; ++i) {
        len = i < LBM__P_PSM ? lbm__stride(n)
              : i < LBM__P_MASK ? lbm__round_up(n * sizeof(lbm_real))
              : i == LBM__P_MASK ? lbm__round_up(n)
              : i == LBM__P_ROWS ? lbm__round_up((size_t)ny)
                                 : lbm__round_up(6 * m * sizeof(lbm_real));
        if (len > ((size_t)-1) - o) return 0;
        o += len;
    }
    return o;
}

/* Bytes of the work block for an nx x ny grid (THE WORK BLOCK): 9 population arrays, 3
   reals and 2 bytes per cell of scratch, the open edges' part. 0 when nx or ny is invalid
   (lbm_cells) or the size would not fit in a size_t. */
LBM_FN size_t lbm_work_bytes(int nx, int ny) { return lbm__part(nx, ny, LBM__P_END); }

/* ---- defaults -------------------------------------------------------------------------- */

/* A periodic edge (rho = 1, velocities 0, no profiles), everything else cleared. */
LBM_FN lbm_edge lbm_default_edge(void) {
    lbm_edge e;
    memset(&e, 0, sizeof e);
    e.kind = LBM_EDGE_PERIODIC;
    e.rho = 1;
    return e;
}

/* No disks (n = 0, every array NULL). */
LBM_FN lbm_disks lbm_default_disks(void) {
    lbm_disks d;
    memset(&d, 0, sizeof d);
    return d;
}

/* Cleared (no cells, no work block, no labels, no disks, budgets 0), then: BGK,
   tau = 1, Lambda = 1/4, rho_wall = 1, periodic edges. */
LBM_FN lbm_grid lbm_default_grid(void) {
    lbm_grid g;
    memset(&g, 0, sizeof g);
    g.collision = LBM_BGK;
    g.tau = 1;
    g.magic = (lbm_real)0.25;
    g.rho_wall = 1;
    g.left = g.right = g.bottom = g.top = lbm_default_edge();
    return g;
}

/* ---- attach ------------------------------------------------------------------------------ */

/* the byte per cell of the work block: 1 where the layout of the populations takes the
   cell to be fluid-like */
LBM_FN unsigned char *lbm__mask(const lbm_grid *g) {
    return (unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_MASK);
}

/* The layout's fluid-like bytes from the present cell types. */
LBM_FN void lbm__mask_from_types(lbm_grid *g) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    unsigned char *m = lbm__mask(g);
    int all = 1;
    for (c = 0; c < n; ++c) {
        m[c] = (unsigned char)lbm__fluidlike(lbm__type(g, c));
        all &= m[c];
    }
    g->store.mask_all = all;
}

/* Sets nx, ny and type (one per cell, NULL: all fluid; lbm_psm_map writes it, so give the
   same array there) and lays the populations out in g->work (checked against
   g->work_bytes first), in the natural order, no populations set yet (lbm_init_*).
   Nothing is written on failure: LBM_ERR_INVALID_ARGUMENT for a NULL g, a bad size or a
   block not aligned to a double, LBM_ERR_WORK_SIZE for a missing or short block. */
LBM_FN int lbm_attach(lbm_grid *g, int nx, int ny, const unsigned char *type) {
    size_t need = lbm_work_bytes(nx, ny);
    unsigned long maps;
    if (!g || need == 0) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    maps = g->store.maps + 1; /* a record made before (lbm_sample_keep) no longer holds */
    g->nx = nx;
    g->ny = ny;
    g->type = type;
    memset(&g->store, 0, sizeof g->store);
    g->store.maps = maps;
    lbm__mask_from_types(g);
    return LBM_OK;
}

/* The grid has cells and a work block, aligned, as long as lbm_work_bytes says (what
   every call that reads the populations relies on). */
LBM_FN int lbm__check_views(const lbm_grid *g) {
    size_t need;
    if (!g) return LBM_ERR_INVALID_ARGUMENT;
    need = lbm_work_bytes(g->nx, g->ny);
    if (need == 0) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    return LBM_OK;
}

/* ---- the lattice ----------------------------------------------------------------------- */

/* lattice constants as functions (the header keeps no data objects): c_i + 1 in two bits
   and -i in four bits per direction of a constant, so that a loop over i pays a shift
   and a mask, not a chain of tests (outside 0..8: cx, cy 0, opposite as i -> -i mod the
   two rings) */
LBM_FN int lbm_cx(int i) { return (unsigned)i < 9u ? (int)((0x20919u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int lbm_cy(int i) { return (unsigned)i < 9u ? (int)((0x2865u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int lbm_opposite(int i) {
    if ((unsigned)i < 9u) return (int)(((uint64_t)0x658721430u >> (4 * i)) & 15u);
    return i == 0 ? 0 : (i <= 4 ? 1 + (i + 1) % 4 : 5 + (i - 3) % 4);
}
LBM_FN lbm_real lbm_weight(int i) {
    return i == 0 ? (lbm_real)(4.0 / 9.0) : i <= 4 ? (lbm_real)(1.0 / 9.0) : (lbm_real)(1.0 / 36.0);
}

/* written out per direction (c_i.u with the zero and unit factors dropped: the
   same numbers as the loop over i with lbm_cx, lbm_cy, lbm_weight) */
#define LBM__EQ(i, W, CU) feq[i] = (W) * rho * (1 + 3 * (CU) + (lbm_real)4.5 * (CU) * (CU) - usq)
LBM_FN void lbm_equilibrium(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real *feq) {
    const lbm_real usq = (lbm_real)1.5 * (ux * ux + uy * uy), w1 = (lbm_real)(1.0 / 9.0), w5 = (lbm_real)(1.0 / 36.0);
    feq[0] = (lbm_real)(4.0 / 9.0) * rho * (1 - usq);
    LBM__EQ(1, w1, ux);
    LBM__EQ(2, w1, uy);
    LBM__EQ(3, w1, -ux);
    LBM__EQ(4, w1, -uy);
    LBM__EQ(5, w5, ux + uy);
    LBM__EQ(6, w5, -ux + uy);
    LBM__EQ(7, w5, -ux - uy);
    LBM__EQ(8, w5, ux - uy);
}
#undef LBM__EQ


/* ---- the storage (see THE STORAGE) ---------------------------------------------------- */

/* Where the populations are: slot i of every cell in s[i] (the physical arrays i and -i
   trade places in the odd layout), the layout's fluid-like byte per cell, whether the
   layout is the odd one and the periodicity it was made for. */
typedef struct lbm__view {
    lbm_real *s[9];
    unsigned char *mask;
    int nx, ny, odd, xp, yp;
} lbm__view;

LBM_FN lbm__view lbm__view_of(const lbm_grid *g) {
    lbm__view v;
    size_t stride = lbm__stride(lbm_cells(g->nx, g->ny));
    unsigned char *b = (unsigned char *)g->work;
    int i;
    v.nx = g->nx;
    v.ny = g->ny;
    v.odd = g->store.odd;
    v.xp = g->store.xp;
    v.yp = g->store.yp;
    for (i = 0; i < 9; ++i) v.s[i] = (lbm_real *)(void *)(b + (size_t)(v.odd ? lbm_opposite(i) : i) * stride);
    v.mask = lbm__mask(g);
    return v;
}

/* the cell c + c_i, wrapped on the periodic axes (xp, yp); -1 beyond a non-periodic edge */
LBM_FN long lbm__beside(const lbm__view *v, size_t c, int i, int xp, int yp) {
    int x = (int)(c % (size_t)v->nx) + lbm_cx(i), y = (int)(c / (size_t)v->nx) + lbm_cy(i);
    if (x < 0 || x >= v->nx) {
        if (!xp) return -1;
        x = x < 0 ? x + v->nx : x - v->nx;
    }
    if (y < 0 || y >= v->ny) {
        if (!yp) return -1;
        y = y < 0 ? y + v->ny : y - v->ny;
    }
    return (long)x + (long)v->nx * (long)y;
}

/* Where population i of cell c is kept: slot i of c in the natural layout, and always for
   a cell the layout takes as non-fluid-like; in the odd layout, slot i of the cell c + c_i
   it has streamed to, or slot -i of c when c + c_i is not fluid-like or beyond an edge. */
LBM_FN lbm_real *lbm__loc(const lbm__view *v, size_t c, int i) {
    long d;
    if (!v->odd || i == 0 || !v->mask[c]) return v->s[i] + c;
    d = lbm__beside(v, c, i, v->xp, v->yp);
    return d >= 0 && v->mask[d] ? v->s[i] + d : v->s[lbm_opposite(i)] + c;
}

/* where population i of an odd-layout fluid-like cell c off the edges is kept: slot i
   of c + off (= c + c_i) when that is fluid-like, else slot o (= -i) of c; v, m and c
   from the caller */
#define LBM__ODD_AT(i, o, off) (m[c + (off)] ? v->s[i] + (c + (off)) : v->s[o] + c)

/* where the nine populations of cell c = x + nx y are kept (lbm__loc for every i), its
   coordinates known */
LBM_FN void lbm__locs_at(const lbm__view *v, size_t c, int x, int y, lbm_real **loc) {
    int i;
    if (!v->odd || !v->mask[c]) { /* written out: a loop reloads v->s[i] after each store */
        loc[0] = v->s[0] + c;
        loc[1] = v->s[1] + c;
        loc[2] = v->s[2] + c;
        loc[3] = v->s[3] + c;
        loc[4] = v->s[4] + c;
        loc[5] = v->s[5] + c;
        loc[6] = v->s[6] + c;
        loc[7] = v->s[7] + c;
        loc[8] = v->s[8] + c;
        return;
    }
    loc[0] = v->s[0] + c;
    if (x > 0 && x < v->nx - 1 && y > 0 && y < v->ny - 1) { /* no edge in reach: plain offsets */
        size_t nx = (size_t)v->nx;
        const unsigned char *m = v->mask;
        loc[1] = LBM__ODD_AT(1, 3, 1);
        loc[2] = LBM__ODD_AT(2, 4, nx);
        loc[3] = LBM__ODD_AT(3, 1, -(size_t)1);
        loc[4] = LBM__ODD_AT(4, 2, -nx);
        loc[5] = LBM__ODD_AT(5, 7, nx + 1);
        loc[6] = LBM__ODD_AT(6, 8, nx - 1);
        loc[7] = LBM__ODD_AT(7, 5, -nx - 1);
        loc[8] = LBM__ODD_AT(8, 6, -nx + 1);
        return;
    }
    for (i = 1; i < 9; ++i) {
        int xs = x + lbm_cx(i), ys = y + lbm_cy(i), in = 1;
        if (xs < 0 || xs >= v->nx) {
            in &= v->xp;
            xs = xs < 0 ? xs + v->nx : xs - v->nx;
        }
        if (ys < 0 || ys >= v->ny) {
            in &= v->yp;
            ys = ys < 0 ? ys + v->ny : ys - v->ny;
        }
        if (in && v->mask[(size_t)xs + (size_t)v->nx * (size_t)ys]) loc[i] = v->s[i] + ((size_t)xs + (size_t)v->nx * (size_t)ys);
        else loc[i] = v->s[lbm_opposite(i)] + c;
    }
}

/* lbm__rho of cell c = x + nx y, its coordinates known: off the edges each place is
   read as it is found (no array of places), summed in the order of i as lbm__rho */
LBM_FN double lbm__rho_at(const lbm__view *v, size_t c, int x, int y) {
    lbm_real *loc[9];
    double r = 0;
    int i;
    if (!v->odd || !v->mask[c]) {
        lbm_real *const *s = v->s;
        r += (double)s[0][c];
        r += (double)s[1][c];
        r += (double)s[2][c];
        r += (double)s[3][c];
        r += (double)s[4][c];
        r += (double)s[5][c];
        r += (double)s[6][c];
        r += (double)s[7][c];
        r += (double)s[8][c];
        return r;
    }
    if (x > 0 && x < v->nx - 1 && y > 0 && y < v->ny - 1) {
        size_t nx = (size_t)v->nx;
        const unsigned char *m = v->mask;
        r += (double)v->s[0][c];
        r += (double)*LBM__ODD_AT(1, 3, 1);
        r += (double)*LBM__ODD_AT(2, 4, nx);
        r += (double)*LBM__ODD_AT(3, 1, -(size_t)1);
        r += (double)*LBM__ODD_AT(4, 2, -nx);
        r += (double)*LBM__ODD_AT(5, 7, nx + 1);
        r += (double)*LBM__ODD_AT(6, 8, nx - 1);
        r += (double)*LBM__ODD_AT(7, 5, -nx - 1);
        r += (double)*LBM__ODD_AT(8, 6, -nx + 1);
        return r;
    }
    lbm__locs_at(v, c, x, y, loc);
    for (i = 0; i < 9; ++i) r += (double)*loc[i];
    return r;
}
#undef LBM__ODD_AT

/* where the nine populations of cell c are kept (lbm__locs_at, one division when the
   layout is the odd one and c fluid-like) */
LBM_FN void lbm__locs(const lbm__view *v, size_t c, lbm_real **loc) {
    int x = 0, y = 0;
    if (v->odd && v->mask[c]) {
        x = (int)(c % (size_t)v->nx);
        y = (int)(c / (size_t)v->nx);
    }
    lbm__locs_at(v, c, x, y, loc);
}

/* the nine populations of cell c in natural order */
LBM_FN void lbm__pops(const lbm__view *v, size_t c, lbm_real *f) {
    lbm_real *loc[9];
    int i;
    lbm__locs(v, c, loc);
    for (i = 0; i < 9; ++i) f[i] = *loc[i];
}

/* density of cell c, summed in double in the order of i */
LBM_FN double lbm__rho(const lbm__view *v, size_t c) {
    lbm_real *loc[9];
    double r = 0;
    int i;
    lbm__locs(v, c, loc);
    for (i = 0; i < 9; ++i) r += (double)*loc[i];
    return r;
}

/* The range of the populations (store.lo, hi, see STABILITY AND FAILED STEPS) widened to
   take n more values in; a NaN makes it unknown. */
LBM_FN void lbm__widen(lbm_grid *g, const lbm_real *f, int n) {
    double lo = g->store.lo, hi = g->store.hi; /* locals: the compiler cannot tell f from the range */
    int i, nan = 0;
    for (i = 0; i < n; ++i) {
        double x = (double)f[i];
        nan |= !(x == x);
        if (x < lo) lo = x;
        if (x > hi) hi = x;
    }
    if (nan) g->store.cert = 0;
    g->store.lo = lo;
    g->store.hi = hi;
}

/* Cell s's fluid-like byte set to `to`, and the populations whose place depends on it
   moved to where the layout now puts them (in the natural layout nothing moves): those of
   cell s and those its fluid-like neighbours stream into s. All are read before any is
   written back: the places they leave are the places they take. zero: cell s's own
   populations become 0. */
LBM_FN void lbm__relayout(lbm__view *v, size_t s, int to, int zero) {
    lbm_real val[17];
    size_t cell[17];
    int dir[17], n = 0, i, k;
    if (!v->odd) {
        v->mask[s] = (unsigned char)to;
        for (i = 0; zero && i < 9; ++i) v->s[i][s] = 0;
        return;
    }
    for (i = 0; i < 9; ++i) {
        cell[n] = s;
        dir[n++] = i;
    }
    for (i = 1; i < 9; ++i) {
        long w = lbm__beside(v, s, i, v->xp, v->yp);
        if (w >= 0 && (size_t)w != s && v->mask[w]) {
            cell[n] = (size_t)w;
            dir[n++] = lbm_opposite(i);
        }
    }
    for (k = 0; k < n; ++k) val[k] = *lbm__loc(v, cell[k], dir[k]);
    v->mask[s] = (unsigned char)to;
    for (k = 0; k < n; ++k) *lbm__loc(v, cell[k], dir[k]) = zero && cell[k] == s ? 0 : val[k];
}

/* The populations of the fluid-like cells of the edges of axis 0 (x) or 1 (y) that point
   across the edge, read into tmp (write = 0) or written from it (write = 1), in a fixed
   order; at most 6 max(nx, ny). */
LBM_FN void lbm__edge_links(const lbm__view *v, int axis, lbm_real *tmp, int write) {
    int m = axis ? v->nx : v->ny, side, p, i;
    size_t k = 0;
    for (side = 0; side < 2; ++side)
        for (p = 0; p < m; ++p) {
            size_t c = axis ? (size_t)p + (size_t)v->nx * (size_t)(side ? v->ny - 1 : 0)
                            : (size_t)v->nx * (size_t)p + (size_t)(side ? v->nx - 1 : 0);
            if (!v->mask[c]) continue;
            for (i = 1; i < 9; ++i) {
                if ((axis ? lbm_cy(i) : lbm_cx(i)) != (side ? 1 : -1)) continue;
                if (write) *lbm__loc(v, c, i) = tmp[k++];
                else tmp[k++] = *lbm__loc(v, c, i);
            }
        }
}

/* The odd layout made for the periodicity (v->xp, v->yp) moved to (xp, yp): only the
   populations crossing an edge whose periodicity changed move (tmp: 6 max(nx, ny) reals). */
LBM_FN void lbm__relayout_edges(lbm__view *v, int xp, int yp, lbm_real *tmp) {
    if (v->odd && xp != v->xp) {
        lbm__edge_links(v, 0, tmp, 0);
        v->xp = xp;
        lbm__edge_links(v, 0, tmp, 1);
    }
    v->xp = xp;
    if (v->odd && yp != v->yp) {
        lbm__edge_links(v, 1, tmp, 0);
        v->yp = yp;
        lbm__edge_links(v, 1, tmp, 1);
    }
    v->yp = yp;
}

/* ---- initial state ------------------------------------------------------------------ */

/* A fresh state: natural layout, the fluid-like bytes from the types, range unknown until
   the values come in. */
LBM_FN lbm__view lbm__fresh(lbm_grid *g) {
    g->store.odd = 0;
    g->store.xp = lbm__xperiodic(g);
    g->store.yp = lbm__yperiodic(g);
    lbm__mask_from_types(g);
    g->store.cert = 1;
    g->store.lo = HUGE_VAL;
    g->store.hi = -HUGE_VAL;
    return lbm__view_of(g);
}

/* f = f^eq(rho, u) on fluid-like cells, 0 on the others (natural layout) */
LBM_FN void lbm__set_cell(lbm_grid *g, const lbm__view *v, size_t c, const lbm_real *feq) {
    int i, fluid = v->mask[c];
    for (i = 0; i < 9; ++i) v->s[i][c] = fluid ? feq[i] : 0;
    if (fluid) lbm__widen(g, feq, 9);
}

/* the status of a cell's initial values: finite (LBM_ERR_NON_FINITE), a density > 0
   whose equilibrium is finite (LBM_ERR_NON_FINITE) and sums to a density > 0
   (LBM_ERR_INVALID_ARGUMENT: a subnormal density rounds to nothing) */
LBM_FN int lbm__init_status(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real *feq) {
    double r = 0;
    int i;
    if (!lbm__finite_r(rho) || !lbm__finite_r(ux) || !lbm__finite_r(uy)) return LBM_ERR_NON_FINITE;
    if (!(rho > 0)) return LBM_ERR_INVALID_ARGUMENT;
    lbm_equilibrium(rho, ux, uy, feq);
    for (i = 0; i < 9; ++i) r += (double)feq[i];
    if (!lbm__finite(r)) return LBM_ERR_NON_FINITE;
    return r > 0 ? LBM_OK : LBM_ERR_INVALID_ARGUMENT;
}

/* f = f^eq(rho, u) on fluid-like cells, 0 on the others, the same rho, u everywhere.
   rho > 0 and finite (LBM_ERR_INVALID_ARGUMENT, LBM_ERR_NON_FINITE with nothing
   written). */
LBM_FN int lbm_init_uniform(lbm_grid *g, lbm_real rho, lbm_real ux, lbm_real uy) {
    lbm_real feq[9];
    lbm__view v;
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    st = lbm__init_status(rho, ux, uy, feq);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    v = lbm__fresh(g);
    for (c = 0; c < n; ++c) lbm__set_cell(g, &v, c, feq);
    return LBM_OK;
}

/* The same with rho, ux, uy per cell (ux, uy may be NULL: 0). Every fluid-like cell's
   values are checked before anything is written. The forcing half-term is omitted at
   t = 0. */
LBM_FN int lbm_init_equilibrium(lbm_grid *g, const lbm_real *rho, const lbm_real *ux, const lbm_real *uy) {
    lbm_real feq[9];
    lbm__view v;
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    if (!rho) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c) {
        if (!lbm__fluidlike(lbm__type(g, c))) continue;
        st = lbm__init_status(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, feq);
        if (st) return st;
    }
    v = lbm__fresh(g);
    for (c = 0; c < n; ++c) {
        lbm_equilibrium(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, feq);
        lbm__set_cell(g, &v, c, feq);
    }
    return LBM_OK;
}

/* Sets the nine populations f[0..8] of cell c (post-collision, natural order, as
   lbm_populations returns them) wherever the layout keeps them, taken as they are: a
   value that is not finite or a density <= 0 is found by lbm_check and refused by the
   next lbm_step. The way to set a state other than an equilibrium (or to restore one).
   LBM_ERR_INVALID_ARGUMENT for a cell out of range or a NULL f, nothing written. */
LBM_FN int lbm_set_populations(lbm_grid *g, long c, const lbm_real *f) {
    lbm__view v;
    int i, st = lbm__check_views(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= lbm_cells(g->nx, g->ny)) return LBM_ERR_INVALID_ARGUMENT;
    v = lbm__view_of(g);
    for (i = 0; i < 9; ++i) *lbm__loc(&v, (size_t)c, i) = f[i];
    if (v.mask[c]) lbm__widen(g, f, 9);
    return LBM_OK;
}

/* The parity of the layout (THE STORAGE) into *odd: 1 after an odd number of steps since
   lbm_init_* or lbm_set_parity (the populations are then kept streamed), else 0. With
   every cell's lbm_populations, the cell types and the budgets it is what a host saves
   to resume a run. LBM_ERR_INVALID_ARGUMENT for a NULL odd or a grid without cells. */
LBM_FN int lbm_get_parity(const lbm_grid *g, int *odd) {
    int st = lbm__check_views(g);
    if (st) return st;
    if (!odd) return LBM_ERR_INVALID_ARGUMENT;
    *odd = g->store.odd;
    return LBM_OK;
}

/* Lays the block out afresh to restore a saved state: the layout of an odd (odd = 1) or
   even (odd = 0) number of steps, made for the present cell types and edges, every
   population 0 until lbm_set_populations sets it (set every cell's). With the types,
   edges and parity the saved run had, each population then sits where that run's next
   step reads it, so the run goes on to the bit (restore g.steps and the budgets too).
   LBM_ERR_INVALID_ARGUMENT for odd not 0 or 1, LBM_ERR_BAD_CELL_TYPE for an unknown
   cell type (nothing written on failure). */
LBM_FN int lbm_set_parity(lbm_grid *g, int odd) {
    lbm__view v;
    size_t n, c;
    int i, st = lbm__check_views(g);
    if (st) return st;
    if (odd != 0 && odd != 1) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; g->type && c < n; ++c)
        if (!lbm__known_type(g->type[c])) return LBM_ERR_BAD_CELL_TYPE;
    v = lbm__fresh(g);
    g->store.odd = odd;
    v.odd = odd;
    for (i = 0; i < 9; ++i) memset(v.s[i], 0, sizeof(lbm_real) * n);
    return LBM_OK;
}

/* ---- checks ------------------------------------------------------------------------- */

/* The grid's scalar parameters and edges (no pass over the cells): what lbm_step
   tests before it starts. */
LBM_FN int lbm__check_params(const lbm_grid *g) {
    const lbm_edge *e[4];
    int k, open = 0, halo = 0;
    if (!lbm__finite_r(g->tau) || !(g->tau > (lbm_real)0.5)) return LBM_ERR_BAD_TAU;
    if (g->collision != LBM_BGK && g->collision != LBM_TRT) return LBM_ERR_INVALID_ARGUMENT;
    if (g->psm_weight != LBM_PSM_B_TAU && g->psm_weight != LBM_PSM_B_EPS) return LBM_ERR_INVALID_ARGUMENT;
    if (g->collision == LBM_TRT && (!lbm__finite_r(g->magic) || !(g->magic > 0))) return LBM_ERR_BAD_TAU;
    if (!lbm__finite_r(g->force[0]) || !lbm__finite_r(g->force[1]) || !lbm__finite_r(g->u_wall[0]) ||
        !lbm__finite_r(g->u_wall[1]) || !lbm__finite_r(g->rho_wall))
        return LBM_ERR_NON_FINITE;
    if (!(g->rho_wall > 0) || g->n_obstacles < 0 || (g->obstacle_ux == NULL) != (g->obstacle_uy == NULL))
        return LBM_ERR_INVALID_ARGUMENT;
    e[0] = &g->left;
    e[1] = &g->right;
    e[2] = &g->bottom;
    e[3] = &g->top;
    if ((e[0]->kind == LBM_EDGE_PERIODIC) != (e[1]->kind == LBM_EDGE_PERIODIC)) return LBM_ERR_BAD_EDGE;
    if ((e[2]->kind == LBM_EDGE_PERIODIC) != (e[3]->kind == LBM_EDGE_PERIODIC)) return LBM_ERR_BAD_EDGE;
    /* open edges (not periodic, not a ghost layer) on x and on y would meet at corners */
    for (k = 0; k < 4; ++k) open |= (e[k]->kind != LBM_EDGE_PERIODIC && e[k]->kind != LBM_EDGE_HALO) << (k / 2);
    if (open == 3) return LBM_ERR_BAD_EDGE;
    for (k = 0; k < 4; ++k) halo |= e[k]->kind == LBM_EDGE_HALO;
    if (halo && g->ibb) return LBM_ERR_BAD_EDGE;
    for (k = 0; k < 4; ++k) {
        /* normal velocity, its profile and the tangential velocity of this edge */
        lbm_real un = k < 2 ? e[k]->ux : e[k]->uy, ut = k < 2 ? e[k]->uy : e[k]->ux;
        const lbm_real *prof = k < 2 ? e[k]->ux_profile : e[k]->uy_profile;
        int kind = e[k]->kind;
        if (kind < LBM_EDGE_PERIODIC || kind > LBM_EDGE_HALO) return LBM_ERR_BAD_EDGE;
        if (kind != LBM_EDGE_PERIODIC && (k < 2 ? g->nx : g->ny) < 3) return LBM_ERR_BAD_EDGE;
        if (kind == LBM_EDGE_PRESSURE && !(e[k]->rho > 0 && lbm__finite_r(e[k]->rho))) return LBM_ERR_BAD_EDGE;
        if ((kind == LBM_EDGE_VELOCITY || kind == LBM_EDGE_PRESSURE) && !lbm__finite_r(ut)) return LBM_ERR_BAD_EDGE;
        if (kind == LBM_EDGE_VELOCITY && prof == NULL && !(fabs((double)un) < 1)) return LBM_ERR_BAD_EDGE;
    }
    return LBM_OK;
}

/* The disks lbm_step uses (g->disks): arrays present, positions, velocities and spins
   finite. One pass over the disks, so the step makes it too. */
LBM_FN int lbm__check_disks(const lbm_grid *g) {
    const lbm_disks *d = g->disks;
    int q;
    if (!d) return LBM_OK;
    if (!g->psm_frac || !g->psm_owner || d->n < 0) return LBM_ERR_INVALID_ARGUMENT;
    if (d->n > 0 && (!d->fx || !d->fy || !d->torque || !d->x || !d->y)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < d->n; ++q)
        if (!lbm__finite_r(d->x[q]) || !lbm__finite_r(d->y[q]) || (d->vx && !lbm__finite_r(d->vx[q])) ||
            (d->vy && !lbm__finite_r(d->vy[q])) || (d->omega && !lbm__finite_r(d->omega[q])))
            return LBM_ERR_NON_FINITE;
    return LBM_OK;
}

/* one cell: its type and what that type needs (status, LBM_OK when fine) */
LBM_FN int lbm__check_cell(const lbm_grid *g, const lbm__view *v, size_t c) {
    lbm_real f[9];
    int t = lbm__type(g, c), i;
    if (!lbm__known_type(t)) return LBM_ERR_BAD_CELL_TYPE;
    if (t == LBM_PARTIAL) {
        int q;
        double e;
        if (!g->disks || !g->psm_frac || !g->psm_owner) return LBM_ERR_INVALID_ARGUMENT;
        q = g->psm_owner[c];
        e = (double)g->psm_frac[c];
        if (q < 0 || q >= g->disks->n || !(e >= 0 && e <= 1)) return LBM_ERR_BAD_CELL_TYPE;
    }
    if (t == LBM_POROUS && !(lbm__sigma(g, c) >= 0 && lbm__sigma(g, c) < 2)) return LBM_ERR_BAD_CELL_TYPE;
    if (g->obstacle && !lbm__fluidlike(t) && (g->obstacle[c] < -1 || g->obstacle[c] >= g->n_obstacles))
        return LBM_ERR_INVALID_ARGUMENT;
    if (lbm__fluidlike(t)) {
        lbm__pops(v, c, f);
        for (i = 0; i < 9; ++i)
            if (!lbm__finite_r(f[i])) return LBM_ERR_NON_FINITE;
    }
    return LBM_OK;
}

LBM_FN int lbm__ibb_check(const lbm_grid *g, const lbm_ibb *b, const lbm__view *v, long *where);
/* Full validation, one pass over the grid: the work block, parameters and edges, the
   disks, every cell (type, porous drag, partial cells' owner and fraction, labels,
   finite populations), the edge profiles and the labelled walls' velocities, and the
   interpolated links of g->ibb. *where (may be NULL) gets the offending cell (profile
   entry, label, link; -1 when the fault is not at an index). */
LBM_FN int lbm_check(const lbm_grid *g, long *where) {
    lbm__view v;
    size_t n, c;
    int st, k;
    if (where) *where = -1;
    st = lbm__check_views(g);
    if (st) return st;
    st = lbm__check_params(g);
    if (st) return st;
    st = lbm__check_disks(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    v = lbm__view_of(g);
    for (c = 0; c < n; ++c) {
        st = lbm__check_cell(g, &v, c);
        if (st) {
            if (where) *where = (long)c;
            return st;
        }
    }
    for (k = 0; k < 4; ++k) {
        const lbm_edge *e = k == 0 ? &g->left : k == 1 ? &g->right : k == 2 ? &g->bottom : &g->top;
        const lbm_real *prof = k < 2 ? e->ux_profile : e->uy_profile;
        int y, m = k < 2 ? g->ny : g->nx;
        if (e->kind != LBM_EDGE_VELOCITY || !prof) continue;
        for (y = 0; y < m; ++y)
            if (!(fabs((double)prof[y]) < 1)) {
                if (where) *where = (long)y;
                return LBM_ERR_BAD_EDGE;
            }
    }
    if (g->obstacle_ux && g->obstacle_uy)
        for (k = 0; k < g->n_obstacles; ++k)
            if (!lbm__finite_r(g->obstacle_ux[k]) || !lbm__finite_r(g->obstacle_uy[k])) {
                if (where) *where = (long)k;
                return LBM_ERR_NON_FINITE;
            }
    if (g->ibb) return lbm__ibb_check(g, g->ibb, &v, where);
    return LBM_OK;
}

/* ---- moving disks: the partially saturated map ----------------------------------------- */

/* x moved by whole periods n into [0, n) (fmod is exact, so far-away images land
   on the same cells) */
LBM_FN double lbm__wrap(double x, int n) {
    double r;
    if (x >= 0 && x < n) return x;
    r = fmod(x, (double)n);
    if (r < 0) r += n;
    return r < n ? r : 0; /* r + n may round up to n */
}
/* r moved by whole periods n to its nearest image, |r| <= n/2 (far away: reduced
   exactly by fmod first) */
LBM_FN double lbm__nearest(double r, int n) {
    if (!(fabs(r) <= n)) r = fmod(r, (double)n);
    return r - n * floor(r / n + 0.5);
}

/* h[s] = sqrt(R^2 - py_s^2) for the eight sub-rows py_s of cell row cy, or -1 where a
   sub-row misses the disk (shared by all the cells of the row) */
LBM_FN void lbm__disk_rows(double cy, double Y, double R, double *h) {
    int j;
    for (j = 0; j < 8; ++j) {
        double py = cy - 0.5 + (j + 0.5) / 8 - Y, h2 = R * R - py * py;
        h[j] = h2 > 0 ? sqrt(h2) : -1;
    }
}
/* Fraction of cell (cx, cy) (unit square centred there) inside the disk (X, Y, R):
   exact 0 or 1 when the cell is wholly outside or inside, else the fraction of an
   8 x 8 grid of sub-cell centres inside (off the cell's covered area by up to ~3/64:
   0.041 at R = 4.3, tests/test_lbm.c; the total solid area is far more accurate, the
   sub-sampling errors averaging out). The sub-centres
   of sub-row j inside are those with |px| < h_j: an interval of i. */
LBM_FN double lbm__disk_fraction_rows(double cx, double cy, double X, double Y, double R, const double *hr) {
    double dx = fabs(cx - X), dy = fabs(cy - Y), nx_ = dx > 0.5 ? dx - 0.5 : 0, ny_ = dy > 0.5 ? dy - 0.5 : 0;
    double a = cx - 0.5 + 0.5 / 8 - X; /* px of sub-centre i: a + i/8 */
    int j, in = 0;
    if (nx_ * nx_ + ny_ * ny_ >= R * R) return 0;
    if ((dx + 0.5) * (dx + 0.5) + (dy + 0.5) * (dy + 0.5) <= R * R) return 1;
    for (j = 0; j < 8; ++j) {
        double h = hr[j], u, v;
        int lo, hi;
        if (h < 0) continue; /* the sub-row misses the disk */
        /* i with -h < a + i/8 < h: the integers strictly inside (u, v) = (8(-h - a), 8(h - a)),
           clipped to 0..7: lo = floor(u) + 1, hi = ceil(v) - 1 (exact, without floor/ceil
           calls); all eight when u < 0 and v > 8, none when v <= 0 or u >= 7 */
        u = 8 * (-h - a);
        v = 8 * (h - a);
        if (u < 0 && v > 8) {
            in += 8;
            continue;
        }
        if (!(v > 0) || !(u < 7)) continue;
        lo = u < 0 ? 0 : (int)u + 1;
        hi = v > 8 ? 7 : ((double)(int)v == v ? (int)v : (int)v + 1) - 1;
        if (hi >= lo) in += hi - lo + 1;
    }
    return in * (1.0 / 64); /* in / 64, exactly */
}

/* Area of the disk of radius R about the origin inside [0, x] x [0, y] (signed: odd in
   x and in y): y xs + P(x) - P(xs) for x, y >= 0 clamped to R, xs = min(x, sqrt(R^2 -
   y^2)), P(t) = (t sqrt(R^2 - t^2) + R^2 asin(t/R)) / 2 the area under the arc. */
LBM_FN double lbm__disk_quadrant(double x, double y, double R) {
    double sx = x < 0 ? -1 : 1, sy = y < 0 ? -1 : 1, ax = fabs(x), ay = fabs(y), xs, h2, pa, pb;
    if (ax > R) ax = R;
    if (ay > R) ay = R;
    h2 = R * R - ay * ay;
    xs = h2 > 0 ? sqrt(h2) : 0;
    if (xs > ax) xs = ax;
    h2 = R * R - ax * ax;
    pa = 0.5 * (ax * (h2 > 0 ? sqrt(h2) : 0) + R * R * asin(R > 0 ? ax / R : 0));
    h2 = R * R - xs * xs;
    pb = 0.5 * (xs * (h2 > 0 ? sqrt(h2) : 0) + R * R * asin(R > 0 ? xs / R : 0));
    return sx * sy * (ay * xs + (pa - pb));
}

/* Fraction of cell (cx, cy) inside the disk (X, Y, R) from the exact area of their
   intersection (the four corners' quadrant areas), exact 0 / 1 away from the rim;
   clamped to [0, 1] against rounding. */
LBM_FN double lbm__disk_fraction_exact(double cx, double cy, double X, double Y, double R) {
    double dx = fabs(cx - X), dy = fabs(cy - Y), nx_ = dx > 0.5 ? dx - 0.5 : 0, ny_ = dy > 0.5 ? dy - 0.5 : 0, a;
    double x1 = cx - 0.5 - X, x2 = cx + 0.5 - X, y1 = cy - 0.5 - Y, y2 = cy + 0.5 - Y;
    if (nx_ * nx_ + ny_ * ny_ >= R * R) return 0;
    if ((dx + 0.5) * (dx + 0.5) + (dy + 0.5) * (dy + 0.5) <= R * R) return 1;
    a = lbm__disk_quadrant(x2, y2, R) - lbm__disk_quadrant(x1, y2, R) - lbm__disk_quadrant(x2, y1, R) +
        lbm__disk_quadrant(x1, y1, R);
    return a < 0 ? 0 : (a > 1 ? 1 : a);
}

/* The index range [lo, hi] of cells a disk of centre x (in [0, n) when periodic),
   radius r can touch along an axis of n cells: one period at most if periodic,
   clipped to the grid if not (0: none). Every conversion to int is in range. */
LBM_FN int lbm__cell_range(double x, double r, int n, int periodic, int *lo, int *hi) {
    double a = floor(x - r) - 1, b = ceil(x + r) + 1;
    if (periodic) {
        if (!(b - a + 1 <= n)) { a = ceil(x - 0.5 * n); b = a + n - 1; } /* each cell's image nearest x */
    } else {
        if (a < 0) a = 0;
        if (b > n - 1) b = n - 1;
        if (a > b) return 0;
    }
    *lo = (int)a; *hi = (int)b;
    return 1;
}

/* rows ja..jb (wrapped into [0, ny) when periodic) meet the band [y0, y1) */
LBM_FN int lbm__rows_meet(int ja, int jb, int ny, int periodic, int y0, int y1) {
    int a;
    if (!periodic || jb - ja + 1 >= ny) return periodic || (jb >= y0 && ja < y1);
    a = ((ja % ny) + ny) % ny; /* the rows a .. a + (jb - ja), and those ny lower */
    return (a + (jb - ja) >= y0 && a < y1) || (a + (jb - ja) - ny >= y0 && a - ny < y1);
}

/* Marks the cells of one disk (centre X, Y already wrapped on periodic axes) in rows
   [y0, y1). The cells are those lbm__cell_range gives (the same images of a periodic
   axis); rows and cells of it that the disk cannot reach (|j - Y|, |i - X| beyond
   R + 1/2: fraction 0 exactly) are skipped without computing anything. dirty (NULL: every
   cell): only the cells whose bit is set there (a bit per cell, words a row), rows of the
   disk without one skipped. */
/* bits lo..hi (0 <= lo <= hi) of a row of 64-bit words: any set; all set */
LBM_FN int lbm__bits_any(const uint64_t *row, int lo, int hi) {
    int wl = lo >> 6, wh = hi >> 6, w;
    uint64_t ml = ~(uint64_t)0 << (lo & 63), mh = ~(uint64_t)0 >> (63 - (hi & 63));
    if (wl == wh) return (row[wl] & ml & mh) != 0;
    if (row[wl] & ml) return 1;
    for (w = wl + 1; w < wh; ++w)
        if (row[w]) return 1;
    return (row[wh] & mh) != 0;
}
LBM_FN void lbm__bits_set(uint64_t *row, int lo, int hi) {
    int wl = lo >> 6, wh = hi >> 6, w;
    uint64_t ml = ~(uint64_t)0 << (lo & 63), mh = ~(uint64_t)0 >> (63 - (hi & 63));
    if (wl == wh) {
        row[wl] |= ml & mh;
        return;
    }
    row[wl] |= ml;
    for (w = wl + 1; w < wh; ++w) row[w] = ~(uint64_t)0;
    row[wh] |= mh;
}
/* the columns il..ih of a disk's box (one period at most) as ranges of [0, nx): 1 or 2 */
LBM_FN int lbm__xranges(const lbm_grid *g, int il, int ih, int xi0, int *lo, int *hi) {
    lo[0] = xi0;
    hi[0] = xi0 + (ih - il);
    if (hi[0] < g->nx) return 1;
    lo[1] = 0;
    hi[1] = hi[0] - g->nx;
    hi[0] = g->nx - 1;
    return 2;
}
LBM_FN void lbm__psm_disk(const lbm_grid *g, int q, double X, double Y, double R, int y0, int y1,
                          unsigned char *type, lbm_real *frac, int *owner, const uint64_t *dirty) {
    int xp = lbm__xperiodic(g), yp = lbm__yperiodic(g), ia, ib, ja, jb, i, j, xi0, yj, il, ih;
    int exact = g->psm_area == LBM_PSM_AREA_EXACT, nr = 0, rlo[2] = {0, 0}, rhi[2] = {0, 0};
    size_t words = ((size_t)g->nx + 63) / 64;
    double xl = ceil(X - R - 0.5), xh = floor(X + R + 0.5);
    if (!lbm__cell_range(Y, R, g->ny, yp, &ja, &jb) || !lbm__rows_meet(ja, jb, g->ny, yp, y0, y1) ||
        !lbm__cell_range(X, R, g->nx, xp, &ia, &ib))
        return;
    /* the columns that can be touched: [il, ih] of [ia, ib] (xl, xh are within a few
       cells of X, so the conversions are in range) */
    il = xl > ia ? (xl > ib ? ib + 1 : (int)xl) : ia;
    ih = xh < ib ? (xh < ia ? ia - 1 : (int)xh) : ib;
    if (il > ih) return;
    xi0 = xp ? ((il % g->nx) + g->nx) % g->nx : il;
    yj = yp ? ((ja % g->ny) + g->ny) % g->ny : ja;
    if (dirty) nr = lbm__xranges(g, il, ih, xi0, rlo, rhi);
    /* the wrapped indices advance with i and j (one modulo per disk, not per cell) */
    for (j = ja; j <= jb; ++j, yj = yj + 1 == g->ny && yp ? 0 : yj + 1) {
        int xi = xi0;
        double hr[8], dy = fabs(j - Y), ny_ = dy > 0.5 ? dy - 0.5 : 0;
        if (yj < y0 || yj >= y1 || ny_ * ny_ >= R * R) continue;
        if (dirty) { /* a row of the disk with no cell to recompute: nothing to do */
            const uint64_t *row = dirty + words * (size_t)yj;
            if (!lbm__bits_any(row, rlo[0], rhi[0]) && (nr < 2 || !lbm__bits_any(row, rlo[1], rhi[1]))) continue;
        }
        if (!exact) lbm__disk_rows(j, Y, R, hr);
        for (i = il; i <= ih; ++i, xi = xi + 1 == g->nx && xp ? 0 : xi + 1) {
            size_t c = (size_t)xi + (size_t)g->nx * (size_t)yj;
            double e;
            if (type[c] != LBM_FLUID && type[c] != LBM_PARTIAL) continue;
            if (dirty && !((dirty[words * (size_t)yj + (size_t)(xi >> 6)] >> (xi & 63)) & 1u)) continue;
            e = exact ? lbm__disk_fraction_exact(i, j, X, Y, R) : lbm__disk_fraction_rows(i, j, X, Y, R, hr);
            if (e > (double)frac[c]) {
                frac[c] = (lbm_real)e;
                owner[c] = q;
                type[c] = LBM_PARTIAL;
            }
        }
    }
}

/* the rows of band b of nb: [y0, y1) */
LBM_FN void lbm__band(int ny, int b, int nb, int *y0, int *y1) {
    *y0 = (int)((long)ny * b / nb);
    *y1 = (int)((long)ny * (b + 1) / nb);
}

/* Marks the cells the disks cover: for every LBM_FLUID or LBM_PARTIAL cell, frac[c] =
   the covered fraction of the cell (of the disk covering most of it, the first of them
   on a tie, owner[c]) and type[c] = LBM_PARTIAL where frac > 0, LBM_FLUID elsewhere
   (cells of other types are left alone; frac 0 and owner -1 there). type must be
   g->type; frac, owner: one per cell. x (y) wraps when the x (y) edges are periodic (a
   disk far outside a periodic box lands on its image's cells). Then sets g->disks,
   g->psm_frac = frac, g->psm_owner = owner; call again whenever the disks move.
   Nothing is changed on failure (a disk count < 0, a NULL array, a non-finite centre
   or radius, a negative radius). With OpenMP the rows are cut into bands, each cleared
   and marked by one thread, every band taking the disks in their order (so a cell sees
   the same disks in the same order for any number of threads). */
/* the arguments of lbm_psm_map (its statuses) */
LBM_FN int lbm__psm_args(const lbm_grid *g, const lbm_disks *d, const unsigned char *type, const lbm_real *frac,
                         const int *owner) {
    int q;
    if (!g || !d || !type || !frac || !owner || lbm_cells(g->nx, g->ny) == 0 || g->type != type || d->n < 0 ||
        (g->psm_area != LBM_PSM_AREA_SAMPLED && g->psm_area != LBM_PSM_AREA_EXACT))
        return LBM_ERR_INVALID_ARGUMENT;
    if (d->n > 0 && (!d->x || !d->y || !d->r)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < d->n; ++q) {
        if (!lbm__finite_r(d->x[q]) || !lbm__finite_r(d->y[q]) || !lbm__finite_r(d->r[q])) return LBM_ERR_NON_FINITE;
        if (!(d->r[q] >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}
/* the bands of rows the threads share (one without OpenMP) */
LBM_FN int lbm__psm_bands(const lbm_grid *g) {
    int nb = 1;
#if defined(_OPENMP)
    nb = omp_get_max_threads(); /* a band per thread, each looking at every disk */
    if (nb > g->ny) nb = g->ny;
    if (nb < 1) nb = 1;
#else
    (void)g;
#endif
    return nb;
}
/* disk k's centre wrapped on the periodic axes */
LBM_FN void lbm__psm_centre(const lbm_grid *g, const lbm_disks *d, int k, double *X, double *Y) {
    *X = (double)d->x[k];
    *Y = (double)d->y[k];
    if (lbm__xperiodic(g)) *X = lbm__wrap(*X, g->nx);
    if (lbm__yperiodic(g)) *Y = lbm__wrap(*Y, g->ny);
}
LBM_FN int lbm_psm_map(lbm_grid *g, const lbm_disks *d, unsigned char *type, lbm_real *frac, int *owner) {
    int b, nb, st = lbm__psm_args(g, d, type, frac, owner);
    if (st) return st;
    nb = lbm__psm_bands(g);
    LBM__OMP(omp parallel for schedule(static))
    for (b = 0; b < nb; ++b) {
        int y0, y1, k;
        size_t c, c1;
        lbm__band(g->ny, b, nb, &y0, &y1);
        c1 = (size_t)g->nx * (size_t)y1;
        for (c = (size_t)g->nx * (size_t)y0; c < c1; ++c) {
            if (type[c] == LBM_PARTIAL) type[c] = LBM_FLUID;
            frac[c] = 0;
            owner[c] = -1;
        }
        for (k = 0; k < d->n; ++k) {
            double X, Y;
            lbm__psm_centre(g, d, k, &X, &Y);
            lbm__psm_disk(g, k, X, Y, (double)d->r[k], y0, y1, type, frac, owner, NULL);
        }
    }
    g->disks = d;
    g->psm_frac = frac;
    g->psm_owner = owner;
    g->store.maps += 1;
    return LBM_OK;
}

/* ---- moving disks: the map updated where they moved ------------------------------------ */

/* lbm_psm_update's block, in this order (each part at a multiple of LBM__ALIGN): a header
   (what the block was last used with), per disk the centre (wrapped) and radius the disk's
   fractions were last computed with and how far it may move from there with every
   fraction the same, and how far with no sub-centre off its list changing sides (double
   each), per disk its gaps (LBM__TK_GAPLEN doubles: the first sub-row of its clearance, the
   sub-rows per group, the least gap but one and the group of the least, then for each group
   of sub-rows how far the disk may move with no sub-centre of those sub-rows changing
   sides; see lbm__psm_clearance), per disk its list of nearest sub-centres
   (lbm__near_block), a byte per disk (moved), the type of each cell as the last call left
   it, a bit per cell (64-bit words, a row after another; the cells this call
   recomputes, 0 between calls), and an int per row (in each band of rows [y0, y1), how
   many rows y0 .. y hold a bit; set by the call that uses them). */
typedef struct lbm__track_head {
    unsigned long magic;
    int nx, ny, n, area, xp, yp;
    const void *type, *frac, *owner;
} lbm__track_head;
#define LBM__TK_MAGIC 0x6c626d72UL
enum { LBM__TK_HEAD = 0, LBM__TK_X = 1, LBM__TK_Y = 2, LBM__TK_R = 3, LBM__TK_CLEAR = 4, LBM__TK_FAR = 5,
       LBM__TK_GAP = 6, LBM__TK_NEAR = 7, LBM__TK_MOVED = 8, LBM__TK_CELLS = 9, LBM__TK_BITS = 10, LBM__TK_ROWS = 11,
       LBM__TK_END = 12 };
/* groups of sub-rows per disk (one sub-row each up to R ~ 2.4), the sub-centres a disk keeps
   in its list of those nearest its circle, and the doubles of its gaps and list */
enum { LBM__TK_NGAP = 40, LBM__TK_GAPLEN = 4 + LBM__TK_NGAP, LBM__TK_NNEAR = 12 };
/* A disk's list of the sub-centres nearest its circle at its reference (lbm__near_store):
   the sub-centre ((2 (n0 + dn) + 1)/16, (2 (m0 + dm) + 1)/16), nearest first, with its own
   bound (how far the disk may move with it on the same side, rounded down to a float;
   +infinity past the list's end) and its side at the reference (-1 inside, +1 outside, 0
   within the map's unsure band). Sixteen bytes a sub-centre, so that the few a step
   tests share a cache line. */
typedef struct lbm__near_entry {
    float bound;
    int32_t dn, dm, side;
} lbm__near_entry;
typedef struct lbm__near_block {
    double n0, m0;
    double cx, cy, cs; /* a centre the disk was checked at, with its radius at the reference, and
                          how far it may move from there with no sub-centre changing sides */
    lbm__near_entry e[LBM__TK_NNEAR];
} lbm__near_block;
/* byte offset of part k of the block (k = LBM__TK_END: its length); 0 for an invalid grid,
   a count < 0 or a length beyond size_t */
LBM_FN size_t lbm__track_part(int nx, int ny, int n, int k) {
    size_t cells = lbm_cells(nx, ny), o = 0, len;
    int i;
    if (cells == 0 || n < 0 || (size_t)n > ((size_t)-1) / 128 / sizeof(double)) return 0;
    for (i = 0; i < k; ++i) {
        len = i == LBM__TK_HEAD    ? lbm__round_up(sizeof(lbm__track_head))
              : i < LBM__TK_GAP    ? lbm__round_up((size_t)n * sizeof(double))
              : i == LBM__TK_GAP   ? lbm__round_up((size_t)n * LBM__TK_GAPLEN * sizeof(double))
              : i == LBM__TK_NEAR  ? lbm__round_up((size_t)n * sizeof(lbm__near_block))
              : i == LBM__TK_MOVED ? lbm__round_up((size_t)n)
              : i == LBM__TK_CELLS ? lbm__round_up(cells)
              : i == LBM__TK_BITS  ? lbm__round_up(((size_t)nx + 63) / 64 * 8 * (size_t)ny)
                                   : lbm__round_up((size_t)ny * sizeof(int));
        if (len > ((size_t)-1) - o) return 0;
        o += len;
    }
    return o;
}

/* Bytes of lbm_psm_update's block for an nx x ny grid and n_disks disks (about 620 per
   disk, 1 per cell and 4 per row); 0 when nx, ny are invalid (lbm_cells), n_disks < 0, or the size
   would not fit in a size_t. */
LBM_FN size_t lbm_psm_track_bytes(int nx, int ny, int n_disks) {
    return lbm__track_part(nx, ny, n_disks, LBM__TK_END);
}

/* floor(t) for |t| < 2^62 (a conversion, not a library call: the sub-row loops' tests),
   +0 for -0 */
LBM_FN double lbm__floor_near(double t) {
    double f = (double)(long long)t; /* t truncated: exact, t being below 2^62 */
    return f > t ? f - 1 : f;
}

/* 1 when the sampled map of disk (X, Y, R) (centre wrapped) follows its sub-centres one
   by one: psm_area sampled, R <= 4096, |X|, |Y| < 1e9 (sub-rows one apart in its loops),
   and its box narrower than a period of each periodic axis (so that every cell it reaches
   is one image) */
LBM_FN int lbm__psm_local(const lbm_grid *g, double X, double Y, double R) {
    if (g->psm_area != LBM_PSM_AREA_SAMPLED || !(R <= 4096) || !(fabs(X) < 1e9 && fabs(Y) < 1e9)) return 0;
    /* ceil(t) = -floor(-t); below 2^62 here */
    if (lbm__xperiodic(g) && !(-lbm__floor_near(-(X + R)) - lbm__floor_near(X - R) + 3 <= g->nx)) return 0;
    if (lbm__yperiodic(g) && !(-lbm__floor_near(-(Y + R)) - lbm__floor_near(Y - R) + 3 <= g->ny)) return 0;
    return 1;
}

/* the unsure band of the map's arithmetic for a disk compared between radius oR and (X, Y, R) */
LBM_FN double lbm__psm_eps(const lbm_grid *g, double oR, double X, double Y, double R) {
    double sc = 4 + R + oR + fabs(X) + fabs(Y) + g->nx + g->ny;
    return 1e-12 * sc * sc;
}
/* the margin the clearance's bounds keep below the distances (far above the map's rounding) */
LBM_FN double lbm__psm_margin(const lbm_grid *g, double X, double Y, double R) {
    return 1e-11 * (4 + R + fabs(X) + fabs(Y) + g->nx + g->ny);
}
/* bound b as a float no larger than b: the float below the rounded one when that is above
   (nextafterf(f, -HUGE_VALF) on the bits: a step towards 0 above it, away from 0 below,
   -FLT_TRUE_MIN from either zero) */
LBM_FN float lbm__float_below(double b) {
    float f = (float)b;
    uint32_t u;
    if (!((double)f > b)) return f;
    memcpy(&u, &f, sizeof u);
    u = f > 0 ? u - 1 : f < 0 ? u + 1 : 0x80000001u;
    memcpy(&f, &u, sizeof f);
    return f;
}
/* the side of a sub-centre with value f = px^2 + py^2 - R^2: -1 inside, +1 outside, 0 within eps */
LBM_FN int32_t lbm__psm_side(double f, double eps) { return f < -eps ? -1 : f > eps ? 1 : 0; }

/* The sub-centres nearest a disk's circle, while lbm__psm_clearance gathers them: the
   LBM__TK_NNEAR + 1 smallest |f| = |px^2 + py^2 - R^2| seen, ascending, each with f and its
   sub-indices (n, m) (the sub-centre ((2n + 1)/16, (2m + 1)/16)). */
typedef struct lbm__nearpt {
    double f, n, m;
} lbm__nearpt;
typedef struct lbm__nearlist {
    lbm__nearpt p[LBM__TK_NNEAR + 1];
    int count;
    double limit; /* |f| from which nothing enters: the last kept once full, else the cap */
} lbm__nearlist;
/* sub-centre (n, m) with value f kept when among the smallest (each sub-centre is offered once) */
LBM_FN void lbm__near_offer(lbm__nearlist *L, double f, double n, double m) {
    double af = fabs(f);
    int i = L->count < LBM__TK_NNEAR + 1 ? L->count++ : LBM__TK_NNEAR;
    for (; i > 0 && fabs(L->p[i - 1].f) > af; --i) L->p[i] = L->p[i - 1];
    L->p[i].f = f;
    L->p[i].n = n;
    L->p[i].m = m;
    if (L->count == LBM__TK_NNEAR + 1) L->limit = fabs(L->p[LBM__TK_NNEAR].f);
}
/* The sub-centres of sub-row m (py = its height - Y) from sub-index n on, a step dn (+1 or
   -1) at a time, offered to the list until one's |f| reaches the list's limit: along the
   row |f| = |px^2 - h^2| grows away from each crossing px = +-h (and from px = 0 where the
   row misses the circle), so past that one every sub-centre of the walk's stretch is at
   least as far. half: the walk stays where px <= 0 (half > 0), px > 0 (half < 0) or
   anywhere (0): a crossing's two walks keep to its side of px = 0, between the crossings
   |f| growing towards px = 0, so that no sub-centre is offered twice (a walk that starts on
   the other side steps on to its own). Returns the first
   sub-centre's |f| (whether or not its side keeps it). */
LBM_FN double lbm__near_walk(lbm__nearlist *L, double X, double py, double R, double m, double n, double dn, int half) {
    double first = -1;
    for (;; n += dn) {
        double px = (2 * n + 1) / 16 - X, f = px * px + py * py - R * R;
        if (first < 0) first = fabs(f);
        if ((half > 0 && px > 0) || (half < 0 && !(px > 0))) {
            if ((half > 0) == (dn < 0)) continue; /* not yet on its side (rounding at a tangent row) */
            break;
        }
        if (!(fabs(f) < L->limit)) break;
        lbm__near_offer(L, f, n, m);
    }
    return first;
}
/* The list as the block keeps it (lbm__near_block); *far: the distance the disk may move
   with no sub-centre outside the list changing sides (the clearance's bound at the smallest
   |f| left out, or at the cap). eps: the map's unsure band at the reference. */
LBM_FN void lbm__near_store(const lbm__nearlist *L, double den, double margin, double eps, double X, double Y,
                            lbm__near_block *nb, double *far) {
    int i, k = L->count < LBM__TK_NNEAR ? L->count : LBM__TK_NNEAR;
    *far = L->limit / den - margin;
    nb->n0 = floor(8 * X);
    nb->m0 = floor(8 * Y);
    for (i = 0; i < LBM__TK_NNEAR; ++i) {
        lbm__near_entry *e = nb->e + i;
        if (i >= k) {
            e->bound = HUGE_VALF;
            e->dn = e->dm = e->side = 0;
            continue;
        }
        e->bound = lbm__float_below(fabs(L->p[i].f) / den - margin);
        e->dn = (int32_t)(L->p[i].n - nb->n0);
        e->dm = (int32_t)(L->p[i].m - nb->m0);
        e->side = lbm__psm_side(L->p[i].f, eps);
    }
}

/* How far the disk (X, Y, R) may move (|(dX, dY)| + |dR|) with every fraction of the
   sampled map the same bits: a lower bound, less a margin far above the rounding of the
   map's arithmetic, of the distance from its circle to the nearest sub-cell centre (the
   points ((2m + 1)/16, (2m' + 1)/16) of every cell), capped at 1/16. While no sub-centre
   crosses the circle each cell keeps its count of sub-centres inside; the map's exact 0
   and 1 tests decide only cells whose sub-centres all lie 1/16 or more off the circle, so
   they agree with that count. Per sub-row the nearest sub-centres are those beside the
   circle's crossings (|px| = h), or beside px = 0 where the row misses the disk, and
   | |P| - R | >= |px^2 + py^2 - R^2| / (2 R + 1/16) wherever it is below 1/16. 0 (the
   fractions compared bit for bit instead) for the exact area, for a disk whose box wraps
   a whole period of a periodic axis, for R > 4096 and for |X| or |Y| >= 1e9.
   gap (LBM__TK_GAPLEN doubles): gap[0] = the first sub-row m0 of the loop (the sub-row
   at height (2 m + 1)/16), gap[1] = w, the sub-rows per group, gap[4 + k] the same bound
   taken over the sub-rows m0 + k w .. m0 + (k + 1) w - 1 only (each at least the whole
   disk's; 0 where the whole disk's is), gap[3] the first group k with the least gap[4 + k]
   and gap[2] the least gap[4 + k] of the other groups: a move shorter than gap[4 + k]
   changes the side of no sub-centre on those sub-rows (each sub-row's bound is the
   argument above applied to that sub-row's sub-centres, with the same margin);
   nb and far (unless NULL): the LBM__TK_NNEAR sub-centres nearest the circle and the bound
   for the rest (lbm__near_store), each sub-row walked from its crossings outwards and
   inwards (lbm__near_walk). */
LBM_FN double lbm__psm_clearance(const lbm_grid *g, double X, double Y, double R, double *gap, lbm__near_block *nb,
                                 double *far) {
    double lo, hi, m, w, best, den = 2 * R + 0.0625, gb[LBM__TK_NGAP], margin;
    int k, grp, left;
    lbm__nearlist L;
    for (k = 0; k < LBM__TK_GAPLEN; ++k) gap[k] = 0;
    if (far) *far = 0;
    if (!lbm__psm_local(g, X, Y, R)) return 0;
    L.count = 0;
    L.limit = den / 16; /* the cap */
    lo = ceil((16 * (Y - R - 0.0625) - 1) / 2);
    hi = floor((16 * (Y + R + 0.0625) - 1) / 2);
    w = ceil((hi - lo + 1) / (double)LBM__TK_NGAP); /* rows below 2^18: the right integer */
    if (w < 1) w = 1;
    best = den / 16;
    for (k = 0; k < LBM__TK_NGAP; ++k) gb[k] = best;
    grp = 0;
    left = (int)w;
    for (m = lo; m <= hi; ++m) {
        double py = (2 * m + 1) / 16 - Y, h2 = R * R - py * py, xc[2], rb = gb[grp];
        int nc = 1;
        xc[0] = X;
        if (h2 > 0) {
            double h = sqrt(h2);
            xc[0] = X - h;
            xc[1] = X + h;
            nc = 2;
        }
        for (k = 0; k < nc; ++k) {
            /* the sub-centres beside the crossing (or px = 0), and the list walked from them:
               leftwards from the one left of it, rightwards from the one right of it */
            double n1 = lbm__floor_near((16 * xc[k] - 1) / 2), half = nc == 2 ? (k == 0 ? 1 : -1) : 0;
            double f1 = lbm__near_walk(&L, X, py, R, m, n1, -1, (int)half);
            double f2 = lbm__near_walk(&L, X, py, R, m, n1 + 1, 1, (int)half);
            if (f1 < rb) rb = f1;
            if (f2 < rb) rb = f2;
        }
        gb[grp] = rb;
        if (rb < best) best = rb;
        if (--left == 0 && grp < LBM__TK_NGAP - 1) {
            ++grp;
            left = (int)w;
        }
    }
    margin = lbm__psm_margin(g, X, Y, R);
    if (nb && far) lbm__near_store(&L, den, margin, lbm__psm_eps(g, R, X, Y, R), X, Y, nb, far);
    grp = 0;
    gap[0] = lo;
    gap[1] = w;
    for (k = 0; k < LBM__TK_NGAP; ++k) {
        gap[4 + k] = gb[k] / den - margin;
        if (gap[4 + k] < gap[4 + grp]) grp = k; /* grp: the group of the least gap */
    }
    gap[3] = grp;
    gap[2] = 1; /* above every gap (each at most 1/16) */
    for (k = 0; k < LBM__TK_NGAP; ++k)
        if (k != grp && gap[4 + k] < gap[2]) gap[2] = gap[4 + k];
    return best / den - margin;
}

/* Sets the bits of the cells of rows [y0, y1) that disk (X, Y, R) (centre wrapped) can
   reach: the cells lbm__psm_disk visits for it. */
LBM_FN void lbm__psm_mark(const lbm_grid *g, double X, double Y, double R, int y0, int y1, uint64_t *bits) {
    int xp = lbm__xperiodic(g), yp = lbm__yperiodic(g), ia, ib, ja, jb, j, xi0, yj, il, ih, nr, rlo[2], rhi[2];
    size_t words = ((size_t)g->nx + 63) / 64;
    double xl = ceil(X - R - 0.5), xh = floor(X + R + 0.5);
    if (!lbm__cell_range(Y, R, g->ny, yp, &ja, &jb) || !lbm__rows_meet(ja, jb, g->ny, yp, y0, y1) ||
        !lbm__cell_range(X, R, g->nx, xp, &ia, &ib))
        return;
    il = xl > ia ? (xl > ib ? ib + 1 : (int)xl) : ia;
    ih = xh < ib ? (xh < ia ? ia - 1 : (int)xh) : ib;
    if (il > ih) return;
    xi0 = xp ? ((il % g->nx) + g->nx) % g->nx : il;
    yj = yp ? ((ja % g->ny) + g->ny) % g->ny : ja;
    nr = lbm__xranges(g, il, ih, xi0, rlo, rhi);
    for (j = ja; j <= jb; ++j, yj = yj + 1 == g->ny && yp ? 0 : yj + 1) {
        double dy = fabs(j - Y), ny_ = dy > 0.5 ? dy - 0.5 : 0;
        if (yj < y0 || yj >= y1 || ny_ * ny_ >= R * R) continue;
        lbm__bits_set(bits + words * (size_t)yj, rlo[0], rhi[0]);
        if (nr == 2) lbm__bits_set(bits + words * (size_t)yj, rlo[1], rhi[1]);
    }
}

/* Sets the bits of cells i0..i1 of row j (cell coordinates about a wrapped centre; wrapped
   on a periodic axis, clipped to the grid on the others) that lie in rows [y0, y1). */
LBM_FN void lbm__psm_mark_cells(const lbm_grid *g, double j, double i0, double i1, int y0, int y1, uint64_t *bits) {
    size_t words = ((size_t)g->nx + 63) / 64;
    int yj, a, b, lo[2], hi[2], nr, r;
    if (lbm__yperiodic(g)) j = lbm__wrap(j, g->ny);
    if (!(j >= y0 && j < y1)) return;
    yj = (int)j;
    if (lbm__xperiodic(g)) {
        a = (int)lbm__wrap(i0, g->nx);
        nr = lbm__xranges(g, 0, (int)(i1 - i0), a, lo, hi);
    } else {
        if (i0 < 0) i0 = 0;
        if (i1 > g->nx - 1) i1 = g->nx - 1;
        if (i0 > i1) return;
        lo[0] = (int)i0;
        hi[0] = (int)i1;
        nr = 1;
    }
    for (r = 0; r < nr; ++r) {
        b = hi[r];
        lbm__bits_set(bits + words * (size_t)yj, lo[r], b);
    }
}
/* The sub-centres x = (2n + 1)/16 of the sub-row at height s strictly inside the disk
   (X, Y, R): n in [a[0], a[1]] (empty: a[0] > a[1]); and in u[0..3] the sub-centres
   beside the ends of that span (beside px = 0 where it is empty), nu of them, whose side
   of the circle the arithmetic may not tell: |px^2 + py^2 - R^2| <= eps. */
LBM_FN void lbm__psm_span(double s, double X, double Y, double R, double eps, double *a, double *u, int *nu) {
    double py = s - Y, h2 = R * R - py * py, c[4];
    int k, nc;
    *nu = 0;
    if (h2 > 0) {
        double h = sqrt(h2);
        a[0] = floor((16 * (X - h) - 1) / 2) + 1; /* the least n with (2n + 1)/16 > X - h */
        a[1] = ceil((16 * (X + h) - 1) / 2) - 1;  /* the largest n with (2n + 1)/16 < X + h */
        c[0] = a[0] - 1;
        c[1] = a[0];
        c[2] = a[1];
        c[3] = a[1] + 1;
        nc = 4;
    } else {
        a[0] = 1;
        a[1] = 0;
        c[0] = floor((16 * X - 1) / 2);
        c[1] = c[0] + 1;
        nc = 2;
    }
    for (k = 0; k < nc; ++k) {
        double px = (2 * c[k] + 1) / 16 - X;
        if (fabs(px * px + py * py - R * R) <= eps) u[(*nu)++] = c[k];
    }
}
/* The cells of sub-row m (at height (2m + 1)/16) whose sampled fraction of the disk can
   differ between its place (oX, oY, oR) and (X, Y, R) (centres wrapped, each box narrower
   than a period): those holding a sub-centre of the sub-row that changed sides of the
   circle, or one the arithmetic may place on either side (within eps, far above the
   rounding of lbm__disk_rows and lbm__disk_fraction_rows, of the circle, at either place).
   Their bits set in rows [y0, y1) of bits; with bits NULL nothing is set. 1 when there is
   such a cell (found before clipping to the grid and to the rows), 0 when there is none. */
LBM_FN int lbm__psm_row_moved(const lbm_grid *g, double m, double oX, double oY, double oR, double X, double Y,
                              double R, double eps, int y0, int y1, uint64_t *bits) {
    double s = (2 * m + 1) / 16, j, A[2], B[2], u[8], lo[2], hi[2];
    double pa = s - oY, pb = s - Y, ha = oR * oR - pa * pa, hb = R * R - pb * pb;
    int nu, nv, k, nr = 0, any = 0;
    if (ha > 0 && hb > 0) {
        /* both circles cross the sub-row: a sub-centre changes sides only between the
           left crossings or between the right ones; within del = eps / h of a crossing
           |px^2 + py^2 - R^2| may be <= eps (the arithmetic's side unsure): widened by it */
        double del, e0, e1, n0, n1, t0;
        ha = sqrt(ha);
        hb = sqrt(hb);
        del = eps / (ha < hb ? ha : hb); /* max(eps / ha, eps / hb): the division is monotonic */
        if (del < 0.0625) {
            for (k = 0; k < 2; ++k) {
                double xa = k ? oX + ha : oX - ha, xb = k ? X + hb : X - hb;
                e0 = (xa < xb ? xa : xb) - del;
                e1 = (xa < xb ? xb : xa) + del;
                /* the sub-centres (2n + 1)/16 in [e0, e1]: n0 = ceil(t0) .. n1 = floor(t1), not
                   empty when n1 >= t0 (n1 an integer) */
                t0 = (16 * e0 - 1) / 2;
                n1 = lbm__floor_near((16 * e1 - 1) / 2);
                if (n1 >= t0) {
                    if (!bits) return 1;
                    n0 = ceil(t0);
                    n1 = floor((16 * e1 - 1) / 2);
                    j = floor((m + 4) / 8);
                    lbm__psm_mark_cells(g, j, floor((n0 + 4) / 8), floor((n1 + 4) / 8), y0, y1, bits);
                    any = 1;
                }
            }
            return any;
        }
    }
    /* a circle misses the sub-row or just touches it: the spans compared */
    lbm__psm_span(s, oX, oY, oR, eps, A, u, &nu);
    lbm__psm_span(s, X, Y, R, eps, B, u + nu, &nv);
    nu += nv;
    /* the sub-centres inside at one place and not the other: 0, 1 or 2 ranges of n */
    if (A[0] > A[1] || B[0] > B[1]) {
        if (A[0] <= A[1]) { lo[nr] = A[0]; hi[nr++] = A[1]; }
        if (B[0] <= B[1]) { lo[nr] = B[0]; hi[nr++] = B[1]; }
    } else if (A[0] > B[1] || B[0] > A[1]) { /* disjoint spans */
        lo[nr] = A[0]; hi[nr++] = A[1];
        lo[nr] = B[0]; hi[nr++] = B[1];
    } else {
        if (A[0] != B[0]) { lo[nr] = A[0] < B[0] ? A[0] : B[0]; hi[nr++] = (A[0] < B[0] ? B[0] : A[0]) - 1; }
        if (A[1] != B[1]) { lo[nr] = (A[1] < B[1] ? A[1] : B[1]) + 1; hi[nr++] = A[1] < B[1] ? B[1] : A[1]; }
    }
    if (!bits) return nr + nu > 0;
    j = floor((m + 4) / 8);
    for (k = 0; k < nr; ++k) lbm__psm_mark_cells(g, j, floor((lo[k] + 4) / 8), floor((hi[k] + 4) / 8), y0, y1, bits);
    for (k = 0; k < nu; ++k) lbm__psm_mark_cells(g, j, floor((u[k] + 4) / 8), floor((u[k] + 4) / 8), y0, y1, bits);
    return nr + nu > 0;
}
/* lbm__psm_row_moved on sub-rows ma .. mb (*any = 1 when one has a cell to recompute); 1
   when bits is NULL and one has (the rest not looked at). */
LBM_FN int lbm__psm_rows_moved(const lbm_grid *g, double ma, double mb, double oX, double oY, double oR, double X,
                               double Y, double R, double eps, int y0, int y1, uint64_t *bits, int *any) {
    for (; ma <= mb; ++ma) {
        if (lbm__psm_row_moved(g, ma, oX, oY, oR, X, Y, R, eps, y0, y1, bits)) {
            *any = 1;
            if (!bits) return 1;
        }
    }
    return 0;
}
/* A disk's reference moved by dist (|(dX, dY)| + |dR|, below its far bound) to (X, Y, R),
   where its fractions are now (only sub-centres of its list changed sides, and their cells
   were recomputed): every sub-centre off the list lies at least far - dist from the circle
   there, each group's sub-centres at least gap - dist, and each listed one's own bound is
   taken afresh (and the list sorted again). Returns the new clearance (the least bound);
   the far bound shrinks with each such move until a move past it takes the clearance,
   gaps and list afresh (lbm__psm_clearance). */
LBM_FN double lbm__psm_rebase(const lbm_grid *g, double X, double Y, double R, double dist, double *gap,
                              lbm__near_block *nb, double *far) {
    double den = 2 * R + 0.0625, margin = lbm__psm_margin(g, X, Y, R), eps = lbm__psm_eps(g, R, X, Y, R), least;
    int i, j, k;
    *far -= dist;
    gap[2] -= dist;
    for (k = 0; k < LBM__TK_NGAP; ++k) gap[4 + k] -= dist;
    least = *far;
    for (i = 0; i < LBM__TK_NNEAR && nb->e[i].bound != HUGE_VALF; ++i) {
        lbm__near_entry e = nb->e[i];
        double px = (2 * (nb->n0 + e.dn) + 1) / 16 - X, py = (2 * (nb->m0 + e.dm) + 1) / 16 - Y;
        double f = px * px + py * py - R * R, b = (fabs(f) < den / 16 ? fabs(f) / den : 0.0625) - margin;
        if (b < least) least = b;
        e.bound = lbm__float_below(b);
        e.side = lbm__psm_side(f, eps);
        for (j = i; j > 0 && nb->e[j - 1].bound > e.bound; --j) nb->e[j] = nb->e[j - 1];
        nb->e[j] = e;
    }
    return least;
}
/* Sets the bits (rows [y0, y1)) of the cells whose sampled fraction of the disk can differ
   between its place (oX, oY, oR) and (X, Y, R) (centres wrapped, each box narrower than a
   period; lbm__psm_row_moved on every sub-row either circle reaches, within 1/32); with
   bits NULL sets nothing and stops at the first such cell. 1 when there is one, 0 when
   every cell keeps its count of sub-centres inside, so its fraction (count / 64; the exact
   0 and 1 tests decide only cells whose sub-centres lie 1/16 or more off the circle) keeps
   its bits. gap (lbm__psm_clearance's at (oX, oY, oR)) and dist (|(X - oX, Y - oY)| +
   |R - oR|, as computed by the caller) skip the sub-rows of each group with dist <
   gap[4 + k] (of every group but gap[3] when dist < gap[2]): there no sub-centre changed
   sides, by the clearance's bound on the distance from the circle at (oX, oY, oR) to the
   sub-centres of those sub-rows; that bound is
   lbm__psm_clearance's own (the same per sub-row test, margin and cap, taken over fewer
   sub-rows), and its margin (1e-11 (4 + R + |X| + |Y| + nx + ny), above 1e-12 of the
   arithmetic's scale) covers the rounding of dist (a few ulps of a number below 1/16).
   Sub-rows outside the groups (the new circle's, beyond the old one's loop) are compared
   in full. */
LBM_FN int lbm__psm_mark_moved(const lbm_grid *g, double oX, double oY, double oR, double X, double Y, double R,
                               const double *gap, double dist, int y0, int y1, uint64_t *bits) {
    double ylo = (oY - oR < Y - R ? oY - oR : Y - R) - 0.03125, yhi = (oY + oR > Y + R ? oY + oR : Y + R) + 0.03125;
    double m, m1 = lbm__floor_near((16 * yhi - 1) / 2), eps = lbm__psm_eps(g, oR, X, Y, R), m0 = gap[0], past;
    int any = 0, w = (int)gap[1], q;
    m = -lbm__floor_near(-((16 * ylo - 1) / 2)); /* ceil (|Y| < 1e9: lbm__psm_local) */
    if (w < 1) return lbm__psm_rows_moved(g, m, m1, oX, oY, oR, X, Y, R, eps, y0, y1, bits, &any) || any;
    /* sub-row m is row m - m0 of gap's loop, in group (m - m0) / w; the sub-rows below
       the groups and past them are compared in full */
    past = m0 + (double)LBM__TK_NGAP * w;
    if (lbm__psm_rows_moved(g, m, m1 < m0 - 1 ? m1 : m0 - 1, oX, oY, oR, X, Y, R, eps, y0, y1, bits, &any))
        return 1;
    if (dist < gap[2]) { /* every group but gap[3] is clear: its sub-rows alone */
        double ga = m0 + gap[3] * w, gz = ga + w - 1;
        if (lbm__psm_rows_moved(g, m > ga ? m : ga, m1 < gz ? m1 : gz, oX, oY, oR, X, Y, R, eps, y0, y1, bits,
                                &any))
            return 1;
    } else
        for (q = m > m0 ? (int)((m - m0) / w) : 0; q < LBM__TK_NGAP && m0 + q * (double)w <= m1; ++q) {
            double ga = m0 + q * (double)w, gz = ga + w - 1;
            if (dist < gap[4 + q]) continue; /* the group is clear */
            if (lbm__psm_rows_moved(g, m > ga ? m : ga, m1 < gz ? m1 : gz, oX, oY, oR, X, Y, R, eps, y0, y1, bits,
                                    &any))
                return 1;
        }
    if (lbm__psm_rows_moved(g, m > past ? m : past, m1, oX, oY, oR, X, Y, R, eps, y0, y1, bits, &any)) return 1;
    return any;
}

/* After a move of dist (|(dX, dY)| + |dR|) below its far bound from the disk's reference, only a
   sub-centre of its list (lbm__near_store) can have changed sides of its circle, and only one
   whose own bound is at most dist: each such one is tested where the disk is now, (X, Y, R),
   with the map's unsure band (|px^2 + py^2 - R^2| <= eps: lbm__psm_mark_moved's eps) counted
   as a change, as is a sub-centre unsure at the reference. Sets the bits (rows [y0, y1)) of
   the cells holding one that changed; with bits NULL stops at the first. 1 when there is one. */
LBM_FN int lbm__psm_near_moved(const lbm_grid *g, const lbm__near_block *nb, double X, double Y, double R,
                               double dist, double eps, int y0, int y1, uint64_t *bits) {
    int i, any = 0;
    for (i = 0; i < LBM__TK_NNEAR; ++i) {
        const lbm__near_entry *e = nb->e + i;
        double n, m, px, py, f;
        if ((double)e->bound > dist) break; /* nearest first: the rest are clear */
        n = nb->n0 + e->dn;
        m = nb->m0 + e->dm;
        px = (2 * n + 1) / 16 - X;
        py = (2 * m + 1) / 16 - Y;
        f = px * px + py * py - R * R;
        if (e->side != 0 && fabs(f) > eps && (f < 0) == (e->side < 0)) continue;
        if (!bits) return 1;
        lbm__psm_mark_cells(g, floor((m + 4) / 8), floor((n + 4) / 8), floor((n + 4) / 8), y0, y1, bits);
        any = 1;
    }
    return any;
}
/* lbm__psm_near_moved's test of a move of dist (below the far bound far) to (X, Y, R), with
   bits NULL: -1 when a listed sub-centre changed sides; else how far the disk may move
   from (X, Y, R) with no sub-centre changing sides (the least of: each tested sub-centre's
   bound taken there, as lbm__psm_rebase takes it; the first untested one's bound less dist,
   the rest being no nearer; far less dist for those off the list). */
LBM_FN double lbm__psm_near_clear(const lbm_grid *g, const lbm__near_block *nb, double X, double Y, double R,
                                  double dist, double far, double eps) {
    double den = 2 * R + 0.0625, margin = lbm__psm_margin(g, X, Y, R), s = far - dist;
    int i;
    for (i = 0; i < LBM__TK_NNEAR; ++i) {
        const lbm__near_entry *e = nb->e + i;
        double px, py, f, b;
        if ((double)e->bound > dist) { /* nearest first: the rest are clear */
            b = (double)e->bound - dist;
            return b < s ? b : s;
        }
        px = (2 * (nb->n0 + e->dn) + 1) / 16 - X;
        py = (2 * (nb->m0 + e->dm) + 1) / 16 - Y;
        f = px * px + py * py - R * R;
        if (!(e->side != 0 && fabs(f) > eps && (f < 0) == (e->side < 0))) return -1;
        b = (fabs(f) < den / 16 ? fabs(f) / den : 0.0625) - margin;
        if (b < s) s = b;
    }
    return s;
}
/* rows (lbm_psm_update's block: in the band from row y0 on, the count of rows holding a
   bit up to each) hold a bit in rows a..b of the band */
LBM_FN int lbm__psm_rows_any(const int *rows, int a, int b, int y0) {
    return rows[b] - (a > y0 ? rows[a - 1] : 0) > 0;
}
/* 0 when no cell of rows [y0, y1) that disk (X, Y, R) (centre wrapped) can reach has its
   bit set: a box of whole cells around the cells lbm__psm_disk visits (its columns ceil(X -
   R - 1/2) .. floor(X + R + 1/2) held by truncation, less one below 0; its rows, those
   within R + 1/2 of Y as it rounds them, held with a row to spare above and, below 0,
   under), taken without floor (1 for a disk too far out or too large for it). */
LBM_FN int lbm__psm_touches(const lbm_grid *g, double X, double Y, double R, int y0, int y1, const uint64_t *bits,
                            size_t words, const int *rows) {
    double xa = X - R - 0.5, ya = Y - R - 0.5;
    int i0, i1, j0, j1, j, yj, nr = 1, lo[2] = {0, 0}, hi[2] = {0, 0}, ra[2], rb[2], nrr = 1, r;
    if (!(R < 1e6 && fabs(X) < 1e8 && fabs(Y) < 1e8)) return 1;
    i0 = (int)xa - (xa < 0); /* truncation: at most the ceiling */
    i1 = (int)(X + R + 0.5); /* at least the floor */
    j0 = (int)ya - (ya < 0);
    j1 = (int)(Y + R + 0.5) + 1;
    if (!lbm__xperiodic(g) && !lbm__yperiodic(g)) { /* the box clipped to the grid and the band */
        int a = j0 > y0 ? j0 : y0, b = j1 < y1 - 1 ? j1 : y1 - 1, wl, wh;
        uint64_t al = 0, ah = 0;
        const uint64_t *row;
        i0 = i0 < 0 ? 0 : i0;
        i1 = i1 > g->nx - 1 ? g->nx - 1 : i1;
        if (a > b || i0 > i1 || !lbm__psm_rows_any(rows, a, b, y0)) return 0;
        wl = i0 >> 6;
        wh = i1 >> 6;
        if (wh - wl > 1) {
            for (j = a; j <= b; ++j)
                if (lbm__bits_any(bits + words * (size_t)j, i0, i1)) return 1;
            return 0;
        }
        for (j = a, row = bits + words * (size_t)a; j <= b; ++j, row += words) {
            al |= row[wl];
            ah |= row[wh];
        }
        al &= ~(uint64_t)0 << (i0 & 63);
        ah &= ~(uint64_t)0 >> (63 - (i1 & 63));
        return wl == wh ? (al & ah) != 0 : (al | ah) != 0;
    }
    if (lbm__xperiodic(g)) {
        if (i1 - i0 + 1 >= g->nx) {
            lo[0] = 0;
            hi[0] = g->nx - 1;
        } else {
            lo[0] = ((i0 % g->nx) + g->nx) % g->nx;
            nr = lbm__xranges(g, i0, i1, lo[0], lo, hi);
        }
    } else {
        lo[0] = i0 < 0 ? 0 : i0;
        hi[0] = i1 > g->nx - 1 ? g->nx - 1 : i1;
        if (lo[0] > hi[0]) return 0;
    }
    if (lbm__yperiodic(g)) {
        if (j1 - j0 + 1 >= g->ny) {
            j0 = 0;
            j1 = g->ny - 1;
        }
    } else {
        if (j0 < 0) j0 = 0;
        if (j1 > g->ny - 1) j1 = g->ny - 1;
    }
    yj = j0; /* j0 wrapped: a division only for a box far off the grid */
    if (yj < 0 || yj >= g->ny) {
        yj %= g->ny;
        if (yj < 0) yj += g->ny;
    }
    /* the box's rows as one or two ranges of [0, ny), clipped to the band */
    ra[0] = yj;
    rb[0] = yj + (j1 - j0);
    if (rb[0] >= g->ny) {
        ra[1] = 0;
        rb[1] = rb[0] - g->ny;
        rb[0] = g->ny - 1;
        nrr = 2;
    }
    for (r = 0; r < nrr; ++r) {
        ra[r] = ra[r] > y0 ? ra[r] : y0;
        rb[r] = rb[r] < y1 - 1 ? rb[r] : y1 - 1;
        if (ra[r] > rb[r] || !lbm__psm_rows_any(rows, ra[r], rb[r], y0)) ra[r] = rb[r] + 1; /* none */
    }
    if (ra[0] > rb[0] && (nrr == 1 || ra[1] > rb[1])) return 0;
    if (nr == 1 && (hi[0] >> 6) - (lo[0] >> 6) <= 1) { /* the box's one or two words of each row ORed first */
        int wl = lo[0] >> 6, wh = hi[0] >> 6;
        uint64_t al = 0, ah = 0, ml = ~(uint64_t)0 << (lo[0] & 63), mh = ~(uint64_t)0 >> (63 - (hi[0] & 63));
        for (r = 0; r < nrr; ++r) {
            const uint64_t *row = bits + words * (size_t)ra[r];
            for (j = ra[r]; j <= rb[r]; ++j, row += words) {
                al |= row[wl];
                ah |= row[wh];
            }
        }
        return wl == wh ? (al & ml & mh) != 0 : ((al & ml) | (ah & mh)) != 0;
    }
    for (r = 0; r < nrr; ++r)
        for (j = ra[r]; j <= rb[r]; ++j) {
            const uint64_t *row = bits + words * (size_t)j;
            if (lbm__bits_any(row, lo[0], hi[0]) || (nr == 2 && lbm__bits_any(row, lo[1], hi[1]))) return 1;
        }
    return 0;
}

/* What lbm_psm_update does for a disk now at (X, Y, R) whose fractions were last computed
   at (oX, oY, oR), with its clearance, far bound, list and gaps from there: 0 nothing (a
   move shorter than its clearance, or one that changed the side of no listed sub-centre:
   its reference kept), 2 nothing but a new reference (a short move past its far bound that
   changed the side of no sub-centre), 3 the cells of the listed sub-centres that changed
   sides (their bounds carried over), 1 the cells where a sub-centre changed sides (a short
   move past its far bound) or every cell it reaches where it was and where it is. */
LBM_FN unsigned char lbm__psm_moved(const lbm_grid *g, double X, double Y, double R, double oX, double oY, double oR,
                                    double clear, double far, lbm__near_block *nb, const double *gap) {
    double dx = X - nb->cx, dy = Y - nb->cy, dist;
    /* within reach of the centre it was last checked at (its radius the reference's) */
    if (!memcmp(&R, &oR, sizeof R) && dx * dx + dy * dy < nb->cs * nb->cs) return 0;
    if (!memcmp(&X, &oX, sizeof X) && !memcmp(&Y, &oY, sizeof Y) && !memcmp(&R, &oR, sizeof R)) return 0;
    dx = X - oX;
    dy = Y - oY;
    dist = sqrt(dx * dx + dy * dy) + fabs(R - oR);
    if (clear > 0 && dist < clear) return 0;
    if (clear > 0 && dist < far && lbm__psm_local(g, X, Y, R)) {
        /* only sub-centres of its list can have changed sides: none did, so nothing to
           recompute, the reference kept and this centre the one checked; else (3) the
           cells of those that did */
        double s = lbm__psm_near_clear(g, nb, X, Y, R, dist, far, lbm__psm_eps(g, oR, X, Y, R));
        if (s < 0) return 3;
        if (!memcmp(&R, &oR, sizeof R)) {
            nb->cx = X;
            nb->cy = Y;
            nb->cs = s > 0 ? s : 0;
        }
        return 0;
    }
    if (clear > 0 && fabs(dx) + fabs(dy) + fabs(R - oR) <= 1 && lbm__psm_local(g, X, Y, R) &&
        !lbm__psm_mark_moved(g, oX, oY, oR, X, Y, R, gap, dist, 0, 0, NULL))
        /* no sub-centre changed sides: nothing to recompute, the fractions at its reference
           being those here to the bit; the reference moved here (2: a new clearance, gaps
           and list) */
        return 2;
    return 1;
}

/* lbm_psm_map's result, to the last bit, recomputing only the cells that the disks which
   moved reach (where they were and where they are) and the cells whose type the host
   changed since the last call (lbm_cover_cell, a plate's rows). A
   disk counts as moved when its centre or radius changed by more than the distance over
   which no fraction's bits can change (with g.psm_area = LBM_PSM_AREA_SAMPLED: the gap
   between its circle and the nearest sub-cell centre, capped at 1/16 of a cell, at its
   last recomputation; LBM_PSM_AREA_EXACT: any change of its bits); after a move shorter
   than a cell (|dX| + |dY| + |dR|, sampled, its box narrower than a period) the cells
   recomputed for it are only those holding a sub-centre that changed sides of its circle
   or lies within rounding of it, and where there is none it keeps the centre and radius
   it is compared with. Each disk keeps the 12 sub-centres nearest its circle and the
   distance to the nearest of the others: a move shorter than that tests those 12 alone
   (moving the reference where it is when one changed sides, the bounds carried over less
   the move; when none did, the disk keeps where it was tested and how far it may move
   from there untested); past it, its sub-rows are taken in 40 groups, each with the gap its disk may
   move with no sub-centre of the group changing sides, and the crossings of the old and new
   circles are compared only on the groups the move does not clear. track (the caller's,
   lbm_psm_track_bytes(nx, ny, d->n) bytes, aligned to a double) keeps what that needs from
   call to call: the disks' centres, radii, clearances, gaps and nearest sub-centres (about
   620 bytes per disk), a byte per cell. A block of zero bytes,
   or one last used with another grid size, periodicity, psm_area, disk count or other
   type / frac / owner arrays, makes the call a full lbm_psm_map (and fills the block).
   Between calls the host may change type (cells turned solid or back) but nothing else
   may write frac, owner or the block (after lbm_psm_map or lbm_ibb_map on these arrays,
   zero the block). Statuses as lbm_psm_map's, and LBM_ERR_WORK_SIZE (block missing or
   short), LBM_ERR_INVALID_ARGUMENT (block not aligned to a double); nothing is changed
   on failure. With OpenMP the rows are shared in bands as in lbm_psm_map (the same bits
   for any number of threads). */
LBM_FN int lbm_psm_update(lbm_grid *g, const lbm_disks *d, unsigned char *type, lbm_real *frac, int *owner,
                          void *track, size_t track_bytes) {
    lbm__track_head h, want;
    unsigned char *tb = (unsigned char *)track, *moved, *cellb;
    double *TX, *TY, *TR, *TC, *TG, *TF;
    lbm__near_block *NB;
    uint64_t *bits;
    int *rowc;
    size_t need, nc, words;
    int st = lbm__psm_args(g, d, type, frac, owner), b, nb, k;
    if (st) return st;
    need = lbm_psm_track_bytes(g->nx, g->ny, d->n);
    if (!track || need == 0 || track_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)track % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    TX = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_X));
    TY = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_Y));
    TR = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_R));
    TC = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_CLEAR));
    TG = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_GAP));
    TF = (double *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_FAR));
    NB = (lbm__near_block *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_NEAR));
    moved = tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_MOVED);
    cellb = tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_CELLS);
    bits = (uint64_t *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_BITS));
    rowc = (int *)(void *)(tb + lbm__track_part(g->nx, g->ny, d->n, LBM__TK_ROWS));
    nc = lbm_cells(g->nx, g->ny);
    words = ((size_t)g->nx + 63) / 64;
    memset(&want, 0, sizeof want);
    want.magic = LBM__TK_MAGIC;
    want.nx = g->nx;
    want.ny = g->ny;
    want.n = d->n;
    want.area = g->psm_area;
    want.xp = lbm__xperiodic(g);
    want.yp = lbm__yperiodic(g);
    want.type = type;
    want.frac = frac;
    want.owner = owner;
    memcpy(&h, tb, sizeof h);
    if (memcmp(&h, &want, sizeof h) != 0) { /* a new block: the full map, then what the next call needs */
        lbm_psm_map(g, d, type, frac, owner);
        memset(moved, 1, (size_t)d->n);
        memcpy(cellb, type, nc);
        memset(bits, 0, words * 8 * (size_t)g->ny);
    } else {
        /* the disks that moved beyond their clearance (or at all, where it is 0) and, after a
           short move, changed the side of a sub-centre; the others keep their reference */
        LBM__OMP(omp parallel for schedule(static))
        for (k = 0; k < d->n; ++k) {
            double X, Y;
            lbm__psm_centre(g, d, k, &X, &Y);
            moved[k] = lbm__psm_moved(g, X, Y, (double)d->r[k], TX[k], TY[k], TR[k], TC[k], TF[k], NB + k,
                                      TG + (size_t)k * LBM__TK_GAPLEN);
        }
        nb = lbm__psm_bands(g);
        LBM__OMP(omp parallel for schedule(static))
        for (b = 0; b < nb; ++b) {
            int y0, y1, q, y, x, any = 0;
            size_t c0, c1, cc, w;
            lbm__band(g->ny, b, nb, &y0, &y1);
            c0 = (size_t)g->nx * (size_t)y0;
            c1 = (size_t)g->nx * (size_t)y1;
            /* the cells whose type the host changed (eight bytes compared at a time) */
            for (cc = c0; cc < c1;) {
                uint64_t ta, tk;
                if (cc + 8 <= c1) {
                    memcpy(&ta, type + cc, 8);
                    memcpy(&tk, cellb + cc, 8);
                    if (ta == tk) {
                        cc += 8;
                        continue;
                    }
                }
                if (type[cc] != cellb[cc]) {
                    x = (int)(cc % (size_t)g->nx);
                    bits[words * (cc / (size_t)g->nx) + (size_t)(x >> 6)] |= (uint64_t)1 << (x & 63);
                }
                ++cc;
            }
            /* the cells a moved disk reached where it was and reaches where it is (after a
               short move, only those where a sub-centre changed sides of its circle) */
            for (q = 0; q < d->n; ++q) {
                double X, Y, R = (double)d->r[q], dx, dy;
                if (moved[q] != 1 && moved[q] != 3) continue;
                lbm__psm_centre(g, d, q, &X, &Y);
                dx = X - TX[q];
                dy = Y - TY[q];
                if (moved[q] == 3) { /* only the cells of its listed sub-centres that changed sides */
                    lbm__psm_near_moved(g, NB + q, X, Y, R,
                                        sqrt(dx * dx + dy * dy) + fabs(R - TR[q]), lbm__psm_eps(g, TR[q], X, Y, R), y0,
                                        y1, bits);
                    continue;
                }
                if (TC[q] > 0 && fabs(dx) + fabs(dy) + fabs(R - TR[q]) <= 1 && lbm__psm_local(g, X, Y, R)) {
                    /* a short move: only the cells where a sub-centre changed sides */
                    lbm__psm_mark_moved(g, TX[q], TY[q], TR[q], X, Y, R, TG + (size_t)q * LBM__TK_GAPLEN,
                                        sqrt(dx * dx + dy * dy) + fabs(R - TR[q]), y0, y1, bits);
                    continue;
                }
                lbm__psm_mark(g, TX[q], TY[q], TR[q], y0, y1, bits);
                lbm__psm_mark(g, X, Y, R, y0, y1, bits);
            }
            /* those cells cleared and mapped again from every disk, in the disks' order */
            for (y = y0; y < y1; ++y) {
                int row = 0;
                for (w = 0; w < words; ++w) {
                    uint64_t m = bits[words * (size_t)y + w];
                    for (x = (int)(64 * w); m; m >>= 1, ++x) {
                        if (!(m & 1u)) continue;
                        cc = (size_t)x + (size_t)g->nx * (size_t)y;
                        if (type[cc] == LBM_PARTIAL) type[cc] = LBM_FLUID;
                        frac[cc] = 0;
                        owner[cc] = -1;
                        any = row = 1;
                    }
                }
                rowc[y] = (y > y0 ? rowc[y - 1] : 0) + row; /* the rows y0 .. y holding a bit */
            }
            for (q = 0; any && q < d->n; ++q) {
                double X, Y, R = (double)d->r[q];
                lbm__psm_centre(g, d, q, &X, &Y);
                if (lbm__psm_touches(g, X, Y, R, y0, y1, bits, words, rowc))
                    lbm__psm_disk(g, q, X, Y, R, y0, y1, type, frac, owner, bits);
            }
            /* the types as this call leaves them, the bits cleared for the next call */
            for (y = y0; any && y < y1; ++y)
                for (w = 0; w < words; ++w) {
                    uint64_t m = bits[words * (size_t)y + w];
                    for (x = (int)(64 * w); m; m >>= 1, ++x)
                        if (m & 1u) cellb[(size_t)x + (size_t)g->nx * (size_t)y] = type[(size_t)x + (size_t)g->nx * (size_t)y];
                    bits[words * (size_t)y + w] = 0;
                }
        }
        g->disks = d;
        g->psm_frac = frac;
        g->psm_owner = owner;
    }
    /* the disks recomputed (moved 1) or with a new reference (2) take their clearance, gaps
       and list afresh where they are; those whose listed sub-centres alone changed sides (3)
       carry theirs over (lbm__psm_rebase) */
    LBM__OMP(omp parallel for schedule(static))
    for (k = 0; k < d->n; ++k) {
        double X, Y, R = (double)d->r[k];
        if (!moved[k]) continue;
        lbm__psm_centre(g, d, k, &X, &Y);
        if (moved[k] == 3) {
            double dx = X - TX[k], dy = Y - TY[k];
            TC[k] = lbm__psm_rebase(g, X, Y, R, sqrt(dx * dx + dy * dy) + fabs(R - TR[k]),
                                    TG + (size_t)k * LBM__TK_GAPLEN, NB + k, TF + k);
        } else
            TC[k] = lbm__psm_clearance(g, X, Y, R, TG + (size_t)k * LBM__TK_GAPLEN, NB + k, TF + k);
        NB[k].cx = X; /* the reference the centre checked at, its clearance the reach */
        NB[k].cy = Y;
        NB[k].cs = TC[k] > 0 ? TC[k] : 0;
        TX[k] = X;
        TY[k] = Y;
        TR[k] = R;
    }
    memcpy(tb, &want, sizeof want);
    g->store.maps += 1;
    return LBM_OK;
}

/* ---- collision ------------------------------------------------------------------------ */

typedef struct lbm__coll {
    lbm_real wp, wm;   /* omega+, omega- */
    lbm_real ap, am;   /* 1 - omega+/2, 1 - omega-/2 (forcing factors) */
    lbm_real fx, fy;   /* force density */
} lbm__coll;

LBM_FN lbm__coll lbm__coll_make(const lbm_grid *g) {
    lbm__coll k;
    double wp = 1.0 / (double)g->tau, wm = wp;
    if (g->collision == LBM_TRT) wm = 1.0 / ((double)g->magic / ((double)g->tau - 0.5) + 0.5);
    k.wp = (lbm_real)wp;
    k.wm = (lbm_real)wm;
    k.ap = (lbm_real)(1 - 0.5 * wp);
    k.am = (lbm_real)(1 - 0.5 * wm);
    k.fx = g->force[0];
    k.fy = g->force[1];
    return k;
}

/* one pair (i, j = -i) with c_i = (CX, CY), weight W: TRT split into even / odd
   parts; uses the locals of LBM__COLLIDE (names ending in an underscore) */
#define LBM__PAIR(fi, fj, CX, CY, W)                                               \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_, cf_ = (CX) * fx_ + (CY) * fy_;     \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real sp_ = (W) * (9 * cu_ * cf_ - 3 * uf_);                            \
        lbm_real sm_ = (W) * 3 * cf_;                                              \
        lbm_real dp_ = ap_ * sp_ - wp_ * ((lbm_real)0.5 * ((fi) + (fj)) - eqp_);   \
        lbm_real dm_ = am_ * sm_ - wm_ * ((lbm_real)0.5 * ((fi) - (fj)) - eqm_);   \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
        ssp_ += sp_;                                                               \
    } while (0)
/* the same without a body force (F = 0): the same arithmetic minus the terms that are
   exactly zero then, so the results are the same numbers (for the fast kernel) */
#define LBM__PAIR_NF(fi, fj, CX, CY, W)                                            \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_;                                    \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real dp_ = wp_ * (eqp_ - (lbm_real)0.5 * ((fi) + (fj)));               \
        lbm_real dm_ = wm_ * (eqm_ - (lbm_real)0.5 * ((fi) - (fj)));               \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
    } while (0)

/* Collides f0..f8 (lvalues) in place; sets rho_out and usq_out = |u|^2. */
#define LBM__COLLIDE(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)          \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm, ap_ = (k).ap, am_ = (k).am;         \
        const lbm_real fx_ = (k).fx, fy_ = (k).fy;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, uf_, seq_, ssp_;                \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = (jx_ + (lbm_real)0.5 * fx_) * inv_;                                      \
        uy_ = (jy_ + (lbm_real)0.5 * fy_) * inv_;                                      \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        uf_ = ux_ * fx_ + uy_ * fy_;                                                   \
        seq_ = 0;                                                                      \
        ssp_ = 0;                                                                      \
        LBM__PAIR(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                                \
        LBM__PAIR(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                                \
        LBM__PAIR(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                               \
        LBM__PAIR(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                              \
        /* rest: f_0^eq = rho - sum of the others, S_0 = -sum of the others, so that */ \
        /* mass is conserved without the bias of the rounded weights */                \
        f0 += ap_ * (-2 * ssp_) - wp_ * (f0 - (rho_ - 2 * seq_));                      \
    } while (0)

/* LBM__COLLIDE for F = 0 (k's force is ignored) */
#define LBM__COLLIDE_NF(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)       \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, seq_;                           \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = jx_ * inv_;                                                              \
        uy_ = jy_ * inv_;                                                              \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        seq_ = 0;                                                                      \
        LBM__PAIR_NF(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                             \
        LBM__PAIR_NF(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                             \
        LBM__PAIR_NF(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                            \
        LBM__PAIR_NF(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                           \
        f0 += wp_ * ((rho_ - 2 * seq_) - f0);                                          \
    } while (0)

/* ---- the step: what a sweep works with and collects ---------------------------------- */

#define LBM__BLOCK 16 /* cells per call of the fixed-length kernel */

/* A sweep over the cells: the grid, the collision, where the populations are, the
   partial cells' force scratch and the open-outflow edges' unknowns gathered before the
   step; commit: write the new populations (else a trial: compute, write nothing, flag). */
typedef struct lbm__sweep {
    const lbm_grid *g;
    lbm__coll k;
    lbm__view v;
    const unsigned char *type;  /* NULL: all fluid */
    lbm_real *pfx, *pfy, *ptq;  /* per cell: force and torque of a partial cell */
    const lbm_real *oq;         /* 3 unknowns per open-outflow edge cell */
    int nx, ny, xp, yp, odd, commit;
} lbm__sweep;

/* What one thread's part of a sweep collects. */
typedef struct lbm__acc {
    double out[4], in[4];  /* budget: mass streamed out / let in through left, right, bottom, top */
    double psm_abs;        /* sum of |force| + |torque| of the partial cells tried */
    lbm_real lo, hi;       /* commit: range of the populations written */
    lbm_real lo16[LBM__BLOCK], hi16[LBM__BLOCK]; /* the same per lane of the fast kernel */
    int budget;            /* count the edges' mass in out / in */
    int neg, nonfinite, badedge;
} lbm__acc;

LBM_FN void lbm__acc_init(lbm__acc *a, int budget) {
    int j;
    memset(a, 0, sizeof *a);
    a->budget = budget;
    a->lo = (lbm_real)HUGE_VAL;
    a->hi = -(lbm_real)HUGE_VAL;
    for (j = 0; j < LBM__BLOCK; ++j) {
        a->lo16[j] = a->lo;
        a->hi16[j] = a->hi;
    }
}
/* the fast kernel's lanes folded into lo, hi */
LBM_FN void lbm__acc_lanes(lbm__acc *a) {
    int j;
    for (j = 0; j < LBM__BLOCK; ++j) {
        if (a->lo16[j] < a->lo) a->lo = a->lo16[j];
        if (a->hi16[j] > a->hi) a->hi = a->hi16[j];
    }
}

/* the stability flags of one cell from its density, |u|^2 and the sum of its new
   populations (finite iff all nine are) */
LBM_FN void lbm__flag(lbm__acc *a, lbm_real rho, lbm_real usq, lbm_real sum) {
    a->neg |= !(rho > 0);
    a->nonfinite |= !(usq + (sum - sum) <= (lbm_real)1e30);
}
LBM_FN lbm_real lbm__sum9(const lbm_real *f) {
    return ((f[0] + f[1]) + (f[2] + f[3])) + ((f[4] + f[5]) + (f[6] + f[7])) + f[8];
}

/* A commit writes the new f_-i where it read f_i (THE STORAGE), widening the range. */
LBM_FN void lbm__put(lbm_real *const *loc, const lbm_real *f, lbm__acc *a) {
    int i;
    for (i = 0; i < 9; ++i) {
        lbm_real v = f[lbm_opposite(i)];
        *loc[i] = v;
        if (v < a->lo) a->lo = v;
        if (v > a->hi) a->hi = v;
    }
}

/* ---- the fast kernel ------------------------------------------------------------------ */

/* Cells j < N (N = LBM__BLOCK for the fixed-length versions): f_i read from p_i[j] (each
   pointer already where its direction is read, THE STORAGE), collided. A commit writes
   the new f_-i to p_i[j] and keeps the smallest and largest of the nine per lane in
   lo[j], hi[j]; a trial writes nothing and returns the stability flags. Restrict-qualified
   parameters (the nine places of a cell are nine different places, and no two cells
   share one), no branches and a known trip count let compilers vectorise both (also gcc
   at -O2, whose "very cheap" cost model needs all three); min and max as a < b ? a : b
   are single vector instructions. A trial stores its flags per cell and reduces them in
   a loop of its own: an int reduction over floating compares in the main loop would keep
   gcc -O2 from vectorising it. The flags: the density, |u|^2 and the new rest population
   f_0 (which carries the sums of the equilibrium and forcing terms: usq + (f0 - f0) is
   NaN when f_0 is not finite). */
#define LBM__KPARAMS(Q)                                                                    \
    Q lbm_real *LBM__RESTRICT p0, Q lbm_real *LBM__RESTRICT p1, Q lbm_real *LBM__RESTRICT p2, \
        Q lbm_real *LBM__RESTRICT p3, Q lbm_real *LBM__RESTRICT p4, Q lbm_real *LBM__RESTRICT p5, \
        Q lbm_real *LBM__RESTRICT p6, Q lbm_real *LBM__RESTRICT p7, Q lbm_real *LBM__RESTRICT p8, \
        const lbm__coll *k
#define LBM__MIN(a, b) ((a) < (b) ? (a) : (b))
#define LBM__MAX(a, b) ((a) < (b) ? (b) : (a))
#define LBM__COMMIT_BODY(N, COLLIDE)                                                       \
    const lbm__coll kk = *k;                                                               \
    int j;                                                                                 \
    for (j = 0; j < (N); ++j) {                                                            \
        lbm_real f0 = p0[j], f1 = p1[j], f2 = p2[j], f3 = p3[j], f4 = p4[j];               \
        lbm_real f5 = p5[j], f6 = p6[j], f7 = p7[j], f8 = p8[j], rho, usq, l_, h_;         \
        COLLIDE(kk, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho, usq);                         \
        (void)rho;                                                                         \
        (void)usq;                                                                         \
        p0[j] = f0; p1[j] = f3; p2[j] = f4; p3[j] = f1; p4[j] = f2;                        \
        p5[j] = f7; p6[j] = f8; p7[j] = f5; p8[j] = f6;                                    \
        l_ = LBM__MIN(LBM__MIN(LBM__MIN(f0, f1), LBM__MIN(f2, f3)),                        \
                      LBM__MIN(LBM__MIN(f4, f5), LBM__MIN(f6, f7)));                       \
        h_ = LBM__MAX(LBM__MAX(LBM__MAX(f0, f1), LBM__MAX(f2, f3)),                        \
                      LBM__MAX(LBM__MAX(f4, f5), LBM__MAX(f6, f7)));                       \
        l_ = LBM__MIN(l_, f8);                                                             \
        h_ = LBM__MAX(h_, f8);                                                             \
        lo[j] = LBM__MIN(lo[j], l_);                                                       \
        hi[j] = LBM__MAX(hi[j], h_);                                                       \
    }
#define LBM__TRIAL_BODY(N, COLLIDE)                                                        \
    const lbm__coll kk = *k;                                                               \
    lbm_real rr[LBM__BLOCK], uu[LBM__BLOCK];                                               \
    int j, neg = 0, nonfinite = 0;                                                         \
    for (j = 0; j < (N); ++j) {                                                            \
        lbm_real f0 = p0[j], f1 = p1[j], f2 = p2[j], f3 = p3[j], f4 = p4[j];               \
        lbm_real f5 = p5[j], f6 = p6[j], f7 = p7[j], f8 = p8[j], rho, usq;                 \
        COLLIDE(kk, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho, usq);                         \
        rr[j] = rho;                                                                       \
        uu[j] = usq + (f0 - f0);                                                           \
    }                                                                                      \
    for (j = 0; j < (N); ++j) {                                                            \
        neg |= !(rr[j] > 0);                                                               \
        nonfinite |= !(uu[j] <= (lbm_real)1e30);                                           \
    }                                                                                      \
    return neg | (nonfinite << 1)

#define LBM__LANES lbm_real *LBM__RESTRICT lo, lbm_real *LBM__RESTRICT hi
LBM_FN void lbm__commit_block(LBM__KPARAMS(), LBM__LANES) { LBM__COMMIT_BODY(LBM__BLOCK, LBM__COLLIDE) }
LBM_FN void lbm__commit_n(LBM__KPARAMS(), LBM__LANES, int n) { LBM__COMMIT_BODY(n, LBM__COLLIDE) }
LBM_FN void lbm__commit_block_nf(LBM__KPARAMS(), LBM__LANES) { LBM__COMMIT_BODY(LBM__BLOCK, LBM__COLLIDE_NF) }
LBM_FN void lbm__commit_n_nf(LBM__KPARAMS(), LBM__LANES, int n) { LBM__COMMIT_BODY(n, LBM__COLLIDE_NF) }
LBM_FN int lbm__trial_block(LBM__KPARAMS(const)) { LBM__TRIAL_BODY(LBM__BLOCK, LBM__COLLIDE); }
LBM_FN int lbm__trial_n(LBM__KPARAMS(const), int n) { LBM__TRIAL_BODY(n, LBM__COLLIDE); }
LBM_FN int lbm__trial_block_nf(LBM__KPARAMS(const)) { LBM__TRIAL_BODY(LBM__BLOCK, LBM__COLLIDE_NF); }
LBM_FN int lbm__trial_n_nf(LBM__KPARAMS(const), int n) { LBM__TRIAL_BODY(n, LBM__COLLIDE_NF); }

/* Fast run [xa, xb) of row y (rm, r0, rp: first cell of rows y-1, y, y+1): plain fluid
   cells whose sources are fluid-like or resting walls, the walls in the directions of the
   bits of `walls`. In the even step direction i reads slot i of x - c_i, or its own slot
   -i behind a wall; in the odd step every cell reads its own slots. */
LBM_FN void lbm__run_fast(const lbm__sweep *w, int walls, size_t rm, size_t r0, size_t rp, int xa, int xb,
                          lbm__acc *a) {
    lbm_real *p[9];
    size_t base[9];
    int dx[9], i, x = xa, fl = 0, nf = w->k.fx == 0 && w->k.fy == 0;
    for (i = 0; i < 9; ++i) {
        int own = w->odd || ((walls >> i) & 1), cy = lbm_cy(i);
        p[i] = w->v.s[own && !w->odd ? lbm_opposite(i) : i];
        base[i] = own ? r0 : cy > 0 ? rm : cy < 0 ? rp : r0;
        dx[i] = own ? 0 : lbm_cx(i);
    }
    /* cell x's place of direction i: p[i][base[i] + x - dx[i]] (x - dx[i] >= 0: the even
       step never starts a run at x = 0) */
#define LBM__AT(i) p[i] + (base[i] + (size_t)(x - dx[i]))
#define LBM__ALL LBM__AT(0), LBM__AT(1), LBM__AT(2), LBM__AT(3), LBM__AT(4), LBM__AT(5), LBM__AT(6), LBM__AT(7), LBM__AT(8), &w->k
    for (; x <= xb - LBM__BLOCK; x += LBM__BLOCK) {
        if (w->commit) {
            if (nf) lbm__commit_block_nf(LBM__ALL, a->lo16, a->hi16);
            else lbm__commit_block(LBM__ALL, a->lo16, a->hi16);
        } else {
            fl |= nf ? lbm__trial_block_nf(LBM__ALL) : lbm__trial_block(LBM__ALL);
        }
    }
    if (x < xb) {
        if (w->commit) {
            if (nf) lbm__commit_n_nf(LBM__ALL, a->lo16, a->hi16, xb - x);
            else lbm__commit_n(LBM__ALL, a->lo16, a->hi16, xb - x);
        } else {
            fl |= nf ? lbm__trial_n_nf(LBM__ALL, xb - x) : lbm__trial_n(LBM__ALL, xb - x);
        }
    }
#undef LBM__ALL
#undef LBM__AT
    a->neg |= fl & 1;
    a->nonfinite |= fl >> 1;
}

/* ---- the step: boundaries ---------------------------------------------------------- */

/* Velocity of wall cell s: per label when the labels' velocities are given, else
   u_wall. Returns 0 (and u_wall) for a label outside [-1, n_obstacles). */
LBM_FN int lbm__wall_u(const lbm_grid *g, size_t s, lbm_real *ux, lbm_real *uy) {
    int k = g->obstacle_ux && g->obstacle_uy && g->obstacle ? g->obstacle[s] : -1;
    int ok = k >= -1 && k < g->n_obstacles;
    if (!ok) k = -1;
    *ux = k >= 0 ? g->obstacle_ux[k] : g->u_wall[0];
    *uy = k >= 0 ? g->obstacle_uy[k] : g->u_wall[1];
    return ok;
}

/* Value of population i that cell (x, y) pulls, from the state before the step:
   streamed from x - c_i, or bounced back if that cell is not fluid-like (with the
   moving wall's term). Returns 0 when the source lies beyond a non-periodic edge. */
LBM_FN int lbm__pull(const lbm_grid *g, const lbm__view *v, int x, int y, int i, lbm_real *val) {
    int nx = g->nx, ny = g->ny, cx = lbm_cx(i), cy = lbm_cy(i), xs = x - cx, ys = y - cy, t;
    size_t s, c = (size_t)x + (size_t)nx * (size_t)y;
    if (xs < 0 || xs >= nx) {
        if (!lbm__xperiodic(g)) return 0;
        xs = xs < 0 ? xs + nx : xs - nx;
    }
    if (ys < 0 || ys >= ny) {
        if (!lbm__yperiodic(g)) return 0;
        ys = ys < 0 ? ys + ny : ys - ny;
    }
    s = (size_t)xs + (size_t)nx * (size_t)ys;
    t = lbm__type(g, s);
    if (lbm__fluidlike(t)) {
        *val = *lbm__loc(v, s, i);
    } else {
        lbm_real back = *lbm__loc(v, c, lbm_opposite(i)), vv = back;
        if (t == LBM_MOVING_WALL) {
            lbm_real wx, wy;
            lbm__wall_u(g, s, &wx, &wy);
            vv += 6 * lbm_weight(i) * g->rho_wall * ((lbm_real)cx * wx + (lbm_real)cy * wy);
        }
        *val = vv;
    }
    return 1;
}

/* Zou-He for the edge column; side 0: x = 0 (unknowns 1, 5, 8), 1: x = nx-1 (3, 6, 7).
   Returns 0 for a velocity edge whose normal velocity (from the profile) is not in
   (-1, 1): the density out / (1 -+ u) would not be positive and finite. */
LBM_FN int lbm__zou_he(const lbm_edge *e, int side, int y, lbm_real *f) {
    lbm_real ux, uy = e->uy, rho, known = f[0] + f[2] + f[4], tr = (lbm_real)0.5 * (f[2] - f[4]);
    if (e->kind == LBM_EDGE_VELOCITY) {
        ux = e->ux_profile ? e->ux_profile[y] : e->ux;
        if (!(fabs((double)ux) < 1)) return 0;
    }
    if (side == 0) {
        lbm_real out = known + 2 * (f[3] + f[6] + f[7]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            rho = out / (1 - ux);
        } else {
            rho = e->rho;
            ux = 1 - out / rho;
        }
        f[1] = f[3] + (lbm_real)(2.0 / 3.0) * rho * ux;
        f[5] = f[7] - tr + (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
        f[8] = f[6] + tr + (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
    } else {
        lbm_real out = known + 2 * (f[1] + f[5] + f[8]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            rho = out / (1 + ux);
        } else {
            rho = e->rho;
            ux = out / rho - 1;
        }
        f[3] = f[1] - (lbm_real)(2.0 / 3.0) * rho * ux;
        f[7] = f[5] + tr - (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
        f[6] = f[8] - tr - (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
    }
    return 1;
}

/* Zou-He on any edge; side 0..3: left, right, bottom, top; pos: the row (x edges) or
   column (y edges) of the cell. A y edge is the x edge of the transposed lattice
   (x <-> y swaps the directions 1 <-> 2, 3 <-> 4, 6 <-> 8). Returns lbm__zou_he's. */
LBM_FN int lbm__zou_he_side(const lbm_edge *e, int side, int pos, lbm_real *f) {
    lbm_edge t;
    lbm_real ft[9];
    int i, P[9], ok;
    if (side < 2) return lbm__zou_he(e, side, pos, f);
    for (i = 0; i < 9; ++i) P[i] = i == 1 ? 2 : i == 2 ? 1 : i == 3 ? 4 : i == 4 ? 3 : i == 6 ? 8 : i == 8 ? 6 : i;
    t = *e;
    t.ux = e->kind == LBM_EDGE_VELOCITY && e->uy_profile ? e->uy_profile[pos] : e->uy;
    t.uy = e->ux;
    t.ux_profile = NULL;
    for (i = 0; i < 9; ++i) ft[i] = f[P[i]];
    ok = lbm__zou_he(&t, side - 2, pos, ft);
    for (i = 0; i < 9; ++i) f[P[i]] = ft[i];
    return ok;
}

/* The three directions of side 0..3 (left, right, bottom, top) that point into the grid
   (un: the edge's unknowns) and the three that point out (ou), each in increasing order
   (the order of the mass ledger's sums). */
LBM_FN void lbm__edge_dirs(int side, int *un, int *ou) {
    int i, j = 0, m = 0;
    for (i = 1; i < 9; ++i) {
        int cn = side == 0 ? lbm_cx(i) : side == 1 ? -lbm_cx(i) : side == 2 ? lbm_cy(i) : -lbm_cy(i);
        if (cn == 1) un[j++] = i;
        if (cn == -1) ou[m++] = i;
    }
}

/* The open-outflow unknowns of edge cell c = (x, y) from the state before the step: the
   ghost column (row) outside copies the edge column (row): an unknown whose ghost source
   lies in a solid cell is bounced back; the others are copied from the neighbouring column
   (row) (zero gradient). un: the three unknown directions. */
LBM_FN void lbm__outflow(const lbm_grid *g, const lbm__view *v, int side, int x, int y, size_t c, const int *un,
                         lbm_real *q) {
    int xn = side == 0 ? x + 1 : side == 1 ? x - 1 : x;
    int yn = side == 2 ? y + 1 : side == 3 ? y - 1 : y;
    int j;
    for (j = 0; j < 3; ++j) {
        int i = un[j], xs = x, ys = y;
        if (side < 2) {
            ys = y - lbm_cy(i);
            if (ys < 0) ys += g->ny;
            if (ys >= g->ny) ys -= g->ny;
        } else {
            xs = x - lbm_cx(i);
            if (xs < 0) xs += g->nx;
            if (xs >= g->nx) xs -= g->nx;
        }
        if (!lbm__fluidlike(lbm__type(g, (size_t)xs + (size_t)g->nx * (size_t)ys)))
            q[j] = *lbm__loc(v, c, lbm_opposite(i));
        else if (!lbm__pull(g, v, xn, yn, i, &q[j]))
            q[j] = 0;
    }
}

/* index of edge cell `pos` of side 0..3 in the open edges' part of the work block (the
   two sides of the non-periodic pair, 3 reals per cell) */
LBM_FN size_t lbm__oq_at(const lbm_grid *g, int side, int pos) {
    return ((size_t)(side & 1) * (size_t)(side < 2 ? g->ny : g->nx) + (size_t)pos) * 3;
}

/* Every open-outflow edge cell's unknowns, gathered before the step (they come from the
   neighbouring column, whose places the step overwrites). */
LBM_FN void lbm__gather_outflow(const lbm_grid *g, const lbm__view *v, lbm_real *q) {
    int side, pos;
    for (side = 0; side < 4; ++side) {
        const lbm_edge *e = side == 0 ? &g->left : side == 1 ? &g->right : side == 2 ? &g->bottom : &g->top;
        int un[3], ou[3], m = side < 2 ? g->ny : g->nx;
        if (e->kind != LBM_EDGE_OUTFLOW) continue;
        lbm__edge_dirs(side, un, ou);
        for (pos = 0; pos < m; ++pos) {
            int x = side == 0 ? 0 : side == 1 ? g->nx - 1 : pos, y = side < 2 ? pos : side == 2 ? 0 : g->ny - 1;
            size_t c = (size_t)x + (size_t)g->nx * (size_t)y;
            if (lbm__fluidlike(lbm__type(g, c))) lbm__outflow(g, v, side, x, y, c, un, q + lbm__oq_at(g, side, pos));
        }
    }
}

/* The edge condition of cell (x, y) on side 0..3: sets its three unknowns in f (raw: the
   values read, where the unknowns' places hold the cell's outgoing populations) and, for
   a budget, books what crossed the edge. */
LBM_FN void lbm__edge(const lbm__sweep *w, int side, int x, int y, const lbm_real *raw, lbm_real *f, lbm__acc *a) {
    const lbm_grid *g = w->g;
    const lbm_edge *e = side == 0 ? &g->left : side == 1 ? &g->right : side == 2 ? &g->bottom : &g->top;
    int un[3], ou[3], j, pos = side < 2 ? y : x;
    lbm__edge_dirs(side, un, ou);
    if (e->kind == LBM_EDGE_OUTFLOW) {
        const lbm_real *q = w->oq + lbm__oq_at(g, side, pos);
        for (j = 0; j < 3; ++j) f[un[j]] = q[j];
    } else if (!lbm__zou_he_side(e, side, pos, f)) {
        a->badedge = 1;
    }
    for (j = 0; a->budget && j < 3; ++j) {
        a->out[side] += (double)raw[lbm_opposite(ou[j])];
        a->in[side] += (double)f[un[j]];
    }
}

/* ---- sub-grids: ghost layers and the halo exchange (SUB-GRIDS) ---------------------------- */

/* the edge is a ghost layer; an open edge (a boundary condition of its own) */
LBM_FN int lbm__halo_edge(const lbm_edge *e) { return e->kind == LBM_EDGE_HALO; }
LBM_FN int lbm__open_edge(const lbm_edge *e) { return e->kind >= LBM_EDGE_VELOCITY && e->kind <= LBM_EDGE_OUTFLOW; }

/* The ghost region column x (row y) belongs to: -1 the left (bottom) ghost layer, +1 the
   right (top) one, 0 the owned cells. */
LBM_FN int lbm__halo_rx(const lbm_grid *g, int x) {
    return x == 0 && lbm__halo_edge(&g->left) ? -1 : x == g->nx - 1 && lbm__halo_edge(&g->right) ? 1 : 0;
}
LBM_FN int lbm__halo_ry(const lbm_grid *g, int y) {
    return y == 0 && lbm__halo_edge(&g->bottom) ? -1 : y == g->ny - 1 && lbm__halo_edge(&g->top) ? 1 : 0;
}
/* cell (x, y) is a ghost: a step leaves it alone, no budget counts it */
LBM_FN int lbm__ghost(const lbm_grid *g, int x, int y) { return lbm__halo_rx(g, x) || lbm__halo_ry(g, y); }

/* The offset (sx, sy) of halo side 0..7 (LBM_HALO_*); 0 when side is not one or its edges
   are not ghost layers (or the grid has no cells). */
LBM_FN int lbm__halo_side(const lbm_grid *g, int side, int *sx, int *sy) {
    if (!g || side < 0 || side >= LBM_HALO_SIDES || lbm_cells(g->nx, g->ny) == 0) return 0;
    *sx = side == 0 || side == 4 || side == 6 ? -1 : side == 1 || side == 5 || side == 7 ? 1 : 0;
    *sy = side == 2 || side == 4 || side == 5 ? -1 : side == 3 || side == 6 || side == 7 ? 1 : 0;
    if ((*sx < 0 && !lbm__halo_edge(&g->left)) || (*sx > 0 && !lbm__halo_edge(&g->right))) return 0;
    if ((*sy < 0 && !lbm__halo_edge(&g->bottom)) || (*sy > 0 && !lbm__halo_edge(&g->top))) return 0;
    return (g->nx >= 3 || *sx == 0) && (g->ny >= 3 || *sy == 0);
}

/* The populations that cross halo side (sx, sy), in one fixed order: the cells of a band
   in row-major order, and each cell's directions i = 1..8. recv = 0: the owned cells next
   to the ghost region (sx, sy) and the i that take each into it (what the neighbour there
   needs); recv = 1: the cells of that ghost region and the i that take each into an owned
   cell (what the step here needs). Both lists name the same global cells and directions
   on the two sides of a cut, so one's pack is the other's unpack. mode 0: count; 1: copy
   each population into out; 2: test in (finite, *bad); 3: copy in into the grid,
   widening [lo[0], lo[1]] with the values that land in fluid-like cells. */
LBM_FN size_t lbm__halo_walk(const lbm_grid *g, int sx, int sy, int recv, int mode, lbm_real *out,
                             const lbm_real *in, int *bad, double *lo) {
    lbm__view v;
    int nx = g->nx, ny = g->ny, xp = lbm__xperiodic(g), yp = lbm__yperiodic(g), x, y, i;
    int xo0 = lbm__halo_edge(&g->left), xo1 = nx - lbm__halo_edge(&g->right);
    int yo0 = lbm__halo_edge(&g->bottom), yo1 = ny - lbm__halo_edge(&g->top);
    int x0 = sx < 0 ? (recv ? 0 : xo0) : sx > 0 ? (recv ? nx - 1 : xo1 - 1) : xo0;
    int y0 = sy < 0 ? (recv ? 0 : yo0) : sy > 0 ? (recv ? ny - 1 : yo1 - 1) : yo0;
    int x1 = sx ? x0 + 1 : xo1, y1 = sy ? y0 + 1 : yo1;
    size_t k = 0;
    memset(&v, 0, sizeof v);
    if (mode) v = lbm__view_of(g);
    for (y = y0; y < y1; ++y)
        for (x = x0; x < x1; ++x)
            for (i = 1; i < 9; ++i) {
                int tx = x + lbm_cx(i), ty = y + lbm_cy(i), rx, ry;
                size_t c = (size_t)x + (size_t)nx * (size_t)y;
                if (tx < 0 || tx >= nx) {
                    if (!xp) continue;
                    tx = tx < 0 ? tx + nx : tx - nx;
                }
                if (ty < 0 || ty >= ny) {
                    if (!yp) continue;
                    ty = ty < 0 ? ty + ny : ty - ny;
                }
                rx = lbm__halo_rx(g, tx);
                ry = lbm__halo_ry(g, ty);
                if (recv ? (rx || ry) : (rx != sx || ry != sy)) continue;
                if (mode == 1) out[k] = *lbm__loc(&v, c, i);
                if (mode == 2 && !lbm__finite_r(in[k])) *bad = 1;
                if (mode == 3) {
                    *lbm__loc(&v, c, i) = in[k];
                    if (v.mask[c] && (double)in[k] < lo[0]) lo[0] = (double)in[k];
                    if (v.mask[c] && (double)in[k] > lo[1]) lo[1] = (double)in[k];
                }
                ++k;
            }
    return k;
}

/* Reals crossing halo side `side` (LBM_HALO_*) per step, each way: what lbm_halo_pack
   writes and lbm_halo_unpack takes. 3 per owned cell along a face, less the two diagonal
   ones at its ends when the other axis is not periodic (they go into a corner's ghost
   cell, another neighbour's, or out of the grid); 1 per corner. The count depends on the
   sizes and edges only, not on the cell types. 0 when side is not a halo side of g (its
   edges are not LBM_EDGE_HALO). */
LBM_FN size_t lbm_halo_count(const lbm_grid *g, int side) {
    int sx, sy;
    if (!lbm__halo_side(g, side, &sx, &sy)) return 0;
    return lbm__halo_walk(g, sx, sy, 0, 0, NULL, NULL, NULL, NULL);
}

/* The populations of the owned cells that stream across halo side `side` into the ghost
   layer there, into buf[0 .. lbm_halo_count) (cap: buf's length), for the neighbour
   across that side to unpack. Reads the grid only. LBM_ERR_BAD_EDGE for a side that is
   not a halo side, LBM_ERR_INVALID_ARGUMENT for a NULL buf, LBM_ERR_CAPACITY for cap <
   lbm_halo_count (nothing written). */
LBM_FN int lbm_halo_pack(const lbm_grid *g, int side, lbm_real *buf, size_t cap) {
    int sx, sy, st = lbm__check_views(g);
    if (st) return st;
    if (!lbm__halo_side(g, side, &sx, &sy)) return LBM_ERR_BAD_EDGE;
    if (!buf) return LBM_ERR_INVALID_ARGUMENT;
    if (cap < lbm__halo_walk(g, sx, sy, 0, 0, NULL, NULL, NULL, NULL)) return LBM_ERR_CAPACITY;
    lbm__halo_walk(g, sx, sy, 0, 1, buf, NULL, NULL, NULL);
    return LBM_OK;
}

/* The buffer the neighbour across halo side `side` packed for its own opposite side (n
   reals, n == lbm_halo_count(g, side)) into the ghost layer of this side: each value
   where this grid's next step reads it, in either layout. LBM_ERR_BAD_EDGE for a side
   that is not a halo side, LBM_ERR_INVALID_ARGUMENT for a NULL buf or n not the count,
   LBM_ERR_NON_FINITE for a value that is not finite (nothing written on failure). */
LBM_FN int lbm_halo_unpack(lbm_grid *g, int side, const lbm_real *buf, size_t n) {
    double lohi[2];
    int sx, sy, bad = 0, st = lbm__check_views(g);
    if (st) return st;
    if (!lbm__halo_side(g, side, &sx, &sy)) return LBM_ERR_BAD_EDGE;
    if (!buf || n != lbm__halo_walk(g, sx, sy, 1, 0, NULL, NULL, NULL, NULL)) return LBM_ERR_INVALID_ARGUMENT;
    lbm__halo_walk(g, sx, sy, 1, 2, NULL, buf, &bad, NULL);
    if (bad) return LBM_ERR_NON_FINITE;
    lohi[0] = g->store.lo;
    lohi[1] = g->store.hi;
    lbm__halo_walk(g, sx, sy, 1, 3, NULL, buf, NULL, lohi);
    g->store.lo = lohi[0];
    g->store.hi = lohi[1];
    return LBM_OK;
}

/* ---- the step: partially saturated and porous cells ----------------------------------- */

/* Noble-Torczynski collision of a cell with solid fraction eps of disk q:
     f_i <- f_i + (1 - B) [collision of f_i with Guo's force] + B Omega_i^s,
     Omega_i^s = f_-i - f_-i^eq(rho, u) + f_i^eq(rho, u_s) - f_i    (the superposition rule),
     B = eps (tau - 1/2) / ((1 - eps) + (tau - 1/2)),
   u_s = v_q + omega_q x (x - X_q) the solid's velocity at the cell centre. The disk
   receives the momentum the solid term takes from the fluid, -B sum_i Omega_i^s c_i,
   and its torque (x - X_q) x that force: kept per cell in the work block (w->pfx, pfy,
   ptq), added to the disks once the whole step has succeeded. The step has checked the
   cell's owner and fraction before (a cell without them keeps its gathered values). */
/* the arm (rx, ry) from disk q's centre to cell (x, y) (nearest periodic image) and
   the disk's velocity u_s = v + omega x r there */
LBM_FN void lbm__solid_velocity(const lbm_grid *g, const lbm_disks *d, int q, int x, int y, double *rx, double *ry,
                                double *usx, double *usy) {
    double om = d->omega ? (double)d->omega[q] : 0;
    *rx = x - (double)d->x[q];
    *ry = y - (double)d->y[q];
    if (lbm__xperiodic(g)) *rx = lbm__nearest(*rx, g->nx);
    if (lbm__yperiodic(g)) *ry = lbm__nearest(*ry, g->ny);
    *usx = (d->vx ? (double)d->vx[q] : 0) - om * *ry;
    *usy = (d->vy ? (double)d->vy[q] : 0) + om * *rx;
}

/* Noble and Torczynski's weighting of the solid term in a cell of solid fraction eps
   (tm = tau - 1/2): eps (tau - 1/2) / ((1 - eps) + (tau - 1/2)) (LBM_PSM_B_TAU), or eps */
LBM_FN double lbm__psm_B(const lbm_grid *g, double eps, double tm) {
    return g->psm_weight == LBM_PSM_B_EPS ? eps : eps * tm / ((1 - eps) + tm);
}

/* partial cell c has a disk and a fraction the step can use */
LBM_FN int lbm__partial_ok(const lbm_grid *g, size_t c) {
    const lbm_disks *d = g->disks;
    int q = d && g->psm_owner && g->psm_frac ? g->psm_owner[c] : -1;
    return q >= 0 && q < d->n && (double)g->psm_frac[c] >= 0 && (double)g->psm_frac[c] <= 1;
}

/* one direction of the PSM blend: o the opposite of i, (CX, CY) = c_i (constants, so that
   the products keep the arithmetic of the general form, c_i as a double) */
#define LBM__PSM_DIR(i, o, CX, CY)                                                           \
    do {                                                                                     \
        double om_ = (double)f[o] - (double)feq[o] + (double)feqs[i] - (double)f[i];         \
        bo[i] = B * om_;                                                                     \
        Fx -= bo[i] * (CX);                                                                  \
        Fy -= bo[i] * (CY);                                                                  \
    } while (0)

LBM_FN void lbm__psm(const lbm__sweep *w, int x, int y, size_t c, lbm_real *f, lbm__acc *a, lbm_real *rho_out,
                     lbm_real *usq_out) {
    const lbm_grid *g = w->g;
    const lbm__coll *k = &w->k;
    const lbm_disks *d = g->disks;
    int q, i;
    double eps, tm = (double)g->tau - 0.5, B, B1;
    double rx, ry, usx, usy, Fx = 0, Fy = 0, tq, bo[9];
    lbm_real fc[9], feq[9], feqs[9], rho, jx, jy, ux, uy, usq;
    *rho_out = 1;
    *usq_out = 0;
    if (!lbm__partial_ok(g, c)) return;
    q = g->psm_owner[c];
    eps = (double)g->psm_frac[c];
    B = lbm__psm_B(g, eps, tm);
    B1 = 1 - B;
    lbm__solid_velocity(g, d, q, x, y, &rx, &ry, &usx, &usy);
    rho = (lbm_real)0 + f[0]; /* the sum in the order of i, from 0 */
    rho += f[1]; rho += f[2]; rho += f[3]; rho += f[4]; rho += f[5]; rho += f[6]; rho += f[7]; rho += f[8];
    for (i = 0; i < 9; ++i) fc[i] = f[i];
    jx = f[1] - f[3] + f[5] - f[6] - f[7] + f[8]; /* sum c_i f_i, in the order of i */
    jy = f[2] - f[4] + f[5] + f[6] - f[7] - f[8];
    ux = (jx + (lbm_real)0.5 * k->fx) / rho;
    uy = (jy + (lbm_real)0.5 * k->fy) / rho;
    lbm_equilibrium(rho, ux, uy, feq);
    lbm_equilibrium(rho, (lbm_real)usx, (lbm_real)usy, feqs);
    LBM__COLLIDE(*k, fc[0], fc[1], fc[2], fc[3], fc[4], fc[5], fc[6], fc[7], fc[8], rho, usq);
    /* Omega^s from the populations before the collision (f is written below) */
    LBM__PSM_DIR(0, 0, 0.0, 0.0);
    LBM__PSM_DIR(1, 3, 1.0, 0.0);
    LBM__PSM_DIR(2, 4, 0.0, 1.0);
    LBM__PSM_DIR(3, 1, -1.0, 0.0);
    LBM__PSM_DIR(4, 2, 0.0, -1.0);
    LBM__PSM_DIR(5, 7, 1.0, 1.0);
    LBM__PSM_DIR(6, 8, -1.0, 1.0);
    LBM__PSM_DIR(7, 5, -1.0, -1.0);
    LBM__PSM_DIR(8, 6, 1.0, -1.0);
    for (i = 0; i < 9; ++i) f[i] = (lbm_real)((double)f[i] + B1 * ((double)fc[i] - (double)f[i]) + bo[i]);
    tq = rx * Fy - ry * Fx;
    w->pfx[c] = (lbm_real)Fx;
    w->pfy[c] = (lbm_real)Fy;
    w->ptq[c] = (lbm_real)tq;
    a->psm_abs += fabs(Fx) + fabs(Fy) + fabs(tq);
    *rho_out = rho;
    *usq_out = usq;
}
#undef LBM__PSM_DIR

/* Brinkman drag F_d = -rho sigma u inside Guo's force; with u = (j + (F_b + F_d)/2)/rho
   solved for u: u = (j + F_b/2) / (rho (1 + sigma/2)). (The step has checked that the
   drag lies in [0, 2), outside which there is no steady solution.) */
LBM_FN void lbm__porous(const lbm__sweep *w, size_t c, lbm_real *f, lbm_real *rho_out, lbm_real *usq_out) {
    lbm__coll kp = w->k;
    lbm_real jx = 0, jy = 0, sg = lbm__sigma(w->g, c), den;
    int i;
    for (i = 0; i < 9; ++i) {
        jx += (lbm_real)lbm_cx(i) * f[i];
        jy += (lbm_real)lbm_cy(i) * f[i];
    }
    den = 1 + (lbm_real)0.5 * sg;
    kp.fx = w->k.fx - sg * (jx + (lbm_real)0.5 * w->k.fx) / den;
    kp.fy = w->k.fy - sg * (jy + (lbm_real)0.5 * w->k.fy) / den;
    LBM__COLLIDE(kp, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], *rho_out, *usq_out);
}

/* Collides the gathered populations f of fluid-like cell c = (x, y) of type t; a trial
   flags the cell (all nine new populations tested). */
LBM_FN void lbm__collide_cell(const lbm__sweep *w, int x, int y, size_t c, int t, lbm_real *f, lbm__acc *a) {
    lbm_real rho, usq;
    if (t == LBM_PARTIAL) lbm__psm(w, x, y, c, f, a, &rho, &usq);
    else if (t == LBM_POROUS) lbm__porous(w, c, f, &rho, &usq);
    else LBM__COLLIDE(w->k, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], rho, usq);
    if (!w->commit) lbm__flag(a, rho, usq, lbm__sum9(f));
}

/* ---- the step: the sweep ------------------------------------------------------------ */

/* A fluid-like cell (x, y), 0 < x < nx - 1 in the even step, off any non-periodic edge,
   whose eight neighbours are all fluid-like: plain gather, no bounce-back or edge tests
   (the same numbers as lbm__cell). rm, r0, rp: rows y-1, y, y+1. */
LBM_FN void lbm__cell_open(const lbm__sweep *w, int x, int y, size_t rm, size_t r0, size_t rp, lbm__acc *a) {
    lbm_real *const *s = w->v.s;
    lbm_real *loc[9], f[9];
    size_t o = (size_t)x, c = r0 + o;
    int i;
    if (w->odd) {
        for (i = 0; i < 9; ++i) loc[i] = s[i] + c;
    } else {
        loc[0] = s[0] + c;
        loc[1] = s[1] + (r0 + o - 1);
        loc[2] = s[2] + (rm + o);
        loc[3] = s[3] + (r0 + o + 1);
        loc[4] = s[4] + (rp + o);
        loc[5] = s[5] + (rm + o - 1);
        loc[6] = s[6] + (rm + o + 1);
        loc[7] = s[7] + (rp + o + 1);
        loc[8] = s[8] + (rp + o - 1);
    }
    for (i = 0; i < 9; ++i) f[i] = *loc[i];
    lbm__collide_cell(w, x, y, c, w->type[c], f, a);
    if (w->commit) lbm__put(loc, f, a);
}

/* Partially covered cells in lanes: the arithmetic of lbm__psm, lane by lane, in a loop of
   fixed length over arrays (no branches), which the compiler vectorises. In: the gathered
   populations f[i][l], each lane's B, 1 - B, solid velocity and arm; out: the new
   populations in f, the force and torque on the disk, rho and |u|^2 of the collision. */
#define LBM__PSM_LANES 8
typedef struct lbm__psm_lanes {
    lbm_real f[9][LBM__PSM_LANES], rho[LBM__PSM_LANES], usq[LBM__PSM_LANES];
    double B[LBM__PSM_LANES], B1[LBM__PSM_LANES], usx[LBM__PSM_LANES], usy[LBM__PSM_LANES];
    double rx[LBM__PSM_LANES], ry[LBM__PSM_LANES], Fx[LBM__PSM_LANES], Fy[LBM__PSM_LANES], tq[LBM__PSM_LANES];
} lbm__psm_lanes;
#define LBM__EQL(e, W, CU, RHO, USQ) e = (W) * (RHO) * (1 + 3 * (CU) + (lbm_real)4.5 * (CU) * (CU) - (USQ))
#define LBM__EQ9(e, RHO, UX, UY)                                                             \
    do {                                                                                     \
        const lbm_real usq_ = (lbm_real)1.5 * ((UX) * (UX) + (UY) * (UY));                   \
        e[0] = (lbm_real)(4.0 / 9.0) * (RHO) * (1 - usq_);                                   \
        LBM__EQL(e[1], w1, (UX), RHO, usq_);                                                 \
        LBM__EQL(e[2], w1, (UY), RHO, usq_);                                                 \
        LBM__EQL(e[3], w1, -(UX), RHO, usq_);                                                \
        LBM__EQL(e[4], w1, -(UY), RHO, usq_);                                                \
        LBM__EQL(e[5], w5, (UX) + (UY), RHO, usq_);                                          \
        LBM__EQL(e[6], w5, -(UX) + (UY), RHO, usq_);                                         \
        LBM__EQL(e[7], w5, -(UX) - (UY), RHO, usq_);                                         \
        LBM__EQL(e[8], w5, (UX) - (UY), RHO, usq_);                                          \
    } while (0)
#define LBM__PSM_LDIR(i, o, CX, CY)                                                          \
    do {                                                                                     \
        double om_ = (double)f[o] - (double)feq[o] + (double)feqs[i] - (double)f[i];         \
        bo[i] = B * om_;                                                                     \
        Fx -= bo[i] * (CX);                                                                  \
        Fy -= bo[i] * (CY);                                                                  \
    } while (0)
LBM_FN void lbm__psm_lanes_run(const lbm__coll *k, lbm__psm_lanes *LBM__RESTRICT p) {
    const lbm__coll kk = *k;
    const lbm_real w1 = (lbm_real)(1.0 / 9.0), w5 = (lbm_real)(1.0 / 36.0);
    int l;
    for (l = 0; l < LBM__PSM_LANES; ++l) {
        lbm_real f[9], fc[9], feq[9], feqs[9], rho, jx, jy, ux, uy, usq, usx, usy;
        double B = p->B[l], B1 = p->B1[l], Fx = 0, Fy = 0, bo[9];
#define LBM__R9(S) S(0) S(1) S(2) S(3) S(4) S(5) S(6) S(7) S(8)
#define LBM__LOAD(i) fc[i] = f[i] = p->f[i][l];
        LBM__R9(LBM__LOAD)
        rho = (lbm_real)0 + f[0];
        rho += f[1]; rho += f[2]; rho += f[3]; rho += f[4]; rho += f[5]; rho += f[6]; rho += f[7]; rho += f[8];
        jx = f[1] - f[3] + f[5] - f[6] - f[7] + f[8];
        jy = f[2] - f[4] + f[5] + f[6] - f[7] - f[8];
        ux = (jx + (lbm_real)0.5 * kk.fx) / rho;
        uy = (jy + (lbm_real)0.5 * kk.fy) / rho;
        usx = (lbm_real)p->usx[l];
        usy = (lbm_real)p->usy[l];
        LBM__EQ9(feq, rho, ux, uy);
        LBM__EQ9(feqs, rho, usx, usy);
        LBM__COLLIDE(kk, fc[0], fc[1], fc[2], fc[3], fc[4], fc[5], fc[6], fc[7], fc[8], rho, usq);
        LBM__PSM_LDIR(0, 0, 0.0, 0.0);
        LBM__PSM_LDIR(1, 3, 1.0, 0.0);
        LBM__PSM_LDIR(2, 4, 0.0, 1.0);
        LBM__PSM_LDIR(3, 1, -1.0, 0.0);
        LBM__PSM_LDIR(4, 2, 0.0, -1.0);
        LBM__PSM_LDIR(5, 7, 1.0, 1.0);
        LBM__PSM_LDIR(6, 8, -1.0, 1.0);
        LBM__PSM_LDIR(7, 5, -1.0, -1.0);
        LBM__PSM_LDIR(8, 6, 1.0, -1.0);
#define LBM__BLEND(i) p->f[i][l] = (lbm_real)((double)f[i] + B1 * ((double)fc[i] - (double)f[i]) + bo[i]);
        LBM__R9(LBM__BLEND)
        p->Fx[l] = Fx;
        p->Fy[l] = Fy;
        p->tq[l] = p->rx[l] * Fy - p->ry[l] * Fx;
        p->rho[l] = rho;
        p->usq[l] = usq;
    }
}
#undef LBM__BLEND
#undef LBM__LOAD
#undef LBM__R9
#undef LBM__PSM_LDIR
#undef LBM__EQ9
#undef LBM__EQL

/* Partial cells [xa, xb) of row y (at most LBM__PSM_LANES), each with eight fluid-like
   neighbours (lbm__cell_open's gather): the same numbers as lbm__cell_open one by one. */
LBM_FN void lbm__psm_run(const lbm__sweep *w, int y, size_t rm, size_t r0, size_t rp, int xa, int xb, lbm__acc *a) {
    lbm_real *const *s = w->v.s;
    const lbm_grid *g = w->g;
    const lbm_disks *d = g->disks;
    lbm_real *loc[LBM__PSM_LANES][9];
    int ok[LBM__PSM_LANES], n = xb - xa, l, i;
    double tm = (double)g->tau - 0.5;
    lbm__psm_lanes p;
    for (l = 0; l < LBM__PSM_LANES; ++l) {
        int x = xa + l;
        size_t o = (size_t)x, c = r0 + o;
        ok[l] = 0;
        p.B[l] = 0; p.B1[l] = 1; p.usx[l] = p.usy[l] = p.rx[l] = p.ry[l] = 0;
        if (l >= n) { /* a lane at rest, not used */
            for (i = 0; i < 9; ++i) p.f[i][l] = (lbm_real)lbm_weight(i);
            continue;
        }
        {
            lbm_real **lc = loc[l];
            int od = w->odd;
            lc[0] = s[0] + c;
            lc[1] = s[1] + (od ? c : r0 + o - 1);
            lc[2] = s[2] + (od ? c : rm + o);
            lc[3] = s[3] + (od ? c : r0 + o + 1);
            lc[4] = s[4] + (od ? c : rp + o);
            lc[5] = s[5] + (od ? c : rm + o - 1);
            lc[6] = s[6] + (od ? c : rm + o + 1);
            lc[7] = s[7] + (od ? c : rp + o + 1);
            lc[8] = s[8] + (od ? c : rp + o - 1);
            p.f[0][l] = *lc[0]; p.f[1][l] = *lc[1]; p.f[2][l] = *lc[2];
            p.f[3][l] = *lc[3]; p.f[4][l] = *lc[4]; p.f[5][l] = *lc[5];
            p.f[6][l] = *lc[6]; p.f[7][l] = *lc[7]; p.f[8][l] = *lc[8];
        }
        if (lbm__partial_ok(g, c)) {
            double eps = (double)g->psm_frac[c], B = lbm__psm_B(g, eps, tm);
            ok[l] = 1;
            p.B[l] = B;
            p.B1[l] = 1 - B;
            lbm__solid_velocity(g, d, g->psm_owner[c], x, y, &p.rx[l], &p.ry[l], &p.usx[l], &p.usy[l]);
        }
    }
    {
        lbm_real f0[9][LBM__PSM_LANES];
        memcpy(f0, p.f, sizeof f0);
        lbm__psm_lanes_run(&w->k, &p);
        for (l = 0; l < n; ++l) {
            size_t c = r0 + (size_t)(xa + l);
            lbm_real f[9], rho = 1, usq = 0, lo = a->lo, hi = a->hi;
            lbm_real (*src)[LBM__PSM_LANES] = ok[l] ? p.f : f0; /* lbm__psm leaves a cell without a disk as it is */
            if (ok[l]) {
                w->pfx[c] = (lbm_real)p.Fx[l];
                w->pfy[c] = (lbm_real)p.Fy[l];
                w->ptq[c] = (lbm_real)p.tq[l];
                a->psm_abs += fabs(p.Fx[l]) + fabs(p.Fy[l]) + fabs(p.tq[l]);
                rho = p.rho[l];
                usq = p.usq[l];
            }
            if (!w->commit) {
                for (i = 0; i < 9; ++i) f[i] = src[i][l];
                lbm__flag(a, rho, usq, lbm__sum9(f));
                continue;
            }
            /* lbm__put: the new f_-i where f_i was read, the range widened in the order of i */
#define LBM__PUT1(i, o)                                                                      \
    do {                                                                                     \
        lbm_real v_ = src[o][l];                                                             \
        *loc[l][i] = v_;                                                                     \
        if (v_ < lo) lo = v_;                                                                \
        if (v_ > hi) hi = v_;                                                                \
    } while (0)
            LBM__PUT1(0, 0); LBM__PUT1(1, 3); LBM__PUT1(2, 4); LBM__PUT1(3, 1); LBM__PUT1(4, 2);
            LBM__PUT1(5, 7); LBM__PUT1(6, 8); LBM__PUT1(7, 5); LBM__PUT1(8, 6);
#undef LBM__PUT1
            a->lo = lo;
            a->hi = hi;
        }
    }
}

/* the fluid-like types as bits (types >= LBM__N_TYPES are none of them) */
#define LBM__FLUIDLIKE_BITS ((1u << LBM_FLUID) | (1u << LBM_POROUS) | (1u << LBM_PARTIAL))
LBM_FN unsigned lbm__fluidlike_bit(unsigned char t) { return t < LBM__N_TYPES ? (LBM__FLUIDLIKE_BITS >> t) & 1u : 0u; }

/* all nine cells around x fluid-like; tm, t0, tp: the rows below, of and above the cell,
   xl, xr: the columns left and right of x */
LBM_FN int lbm__open3(const unsigned char *tm, const unsigned char *t0, const unsigned char *tp, int xl, int x,
                      int xr) {
    return (int)(lbm__fluidlike_bit(tm[xl]) & lbm__fluidlike_bit(tm[x]) & lbm__fluidlike_bit(tm[xr]) &
                 lbm__fluidlike_bit(t0[xl]) & lbm__fluidlike_bit(t0[x]) & lbm__fluidlike_bit(t0[xr]) &
                 lbm__fluidlike_bit(tp[xl]) & lbm__fluidlike_bit(tp[x]) & lbm__fluidlike_bit(tp[xr]));
}

/* The resting walls around plain fluid cell x (bit i set: its source x - c_i is
   LBM_SOLID), or -1 when the cell is not plain fluid or a source is neither fluid-like
   nor a resting wall (the fast kernel's condition). */
LBM_FN int lbm__walls(const unsigned char *tm, const unsigned char *t0, const unsigned char *tp, int xl, int x,
                      int xr) {
    unsigned char src[9];
    int i, m = 0;
    if (t0[x] != LBM_FLUID) return -1;
    if (!(tm[xl] | tm[x] | tm[xr] | t0[xl] | t0[xr] | tp[xl] | tp[x] | tp[xr])) return 0;
    src[1] = t0[xl];
    src[2] = tm[x];
    src[3] = t0[xr];
    src[4] = tp[x];
    src[5] = tm[xl];
    src[6] = tm[xr];
    src[7] = tp[xr];
    src[8] = tp[xl];
    for (i = 1; i < 9; ++i) {
        if (src[i] == LBM_SOLID) m |= 1 << i;
        else if (!lbm__fluidlike_bit(src[i])) return -1;
    }
    return m;
}

/* Any cell (x, y), direction by direction: a cell that is not fluid-like gets zeros; a
   fluid-like one gathers each population (streamed, bounced back with a moving wall's
   term, or set by its edge), collides and a commit writes each new f_-i where f_i was
   read. (The types were checked before the step.) */
LBM_FN void lbm__cell(const lbm__sweep *w, int x, int y, lbm__acc *a) {
    const lbm_grid *g = w->g;
    size_t c = (size_t)x + (size_t)w->nx * (size_t)y;
    lbm_real *loc[9], raw[9], f[9];
    int i, side = -1, t = w->type ? (int)w->type[c] : LBM_FLUID;
    if (lbm__ghost(g, x, y)) return;
    if (!lbm__fluidlike(t)) {
        for (i = 0; w->commit && i < 9; ++i) w->v.s[i][c] = 0;
        return;
    }
    for (i = 0; i < 9; ++i) {
        int cx = lbm_cx(i), cy = lbm_cy(i), xs = x - cx, ys = y - cy, ts = -1;
        size_t s = c;
        if (xs < 0 || xs >= w->nx) xs = !w->xp ? -1 : xs < 0 ? xs + w->nx : xs - w->nx;
        if (ys < 0 || ys >= w->ny) ys = !w->yp ? -1 : ys < 0 ? ys + w->ny : ys - w->ny;
        if (xs >= 0 && ys >= 0) {
            s = (size_t)xs + (size_t)w->nx * (size_t)ys;
            ts = w->type ? (int)w->type[s] : LBM_FLUID;
        }
        if (w->odd) loc[i] = w->v.s[i] + c;
        else loc[i] = ts >= 0 && lbm__fluidlike(ts) ? w->v.s[i] + s : w->v.s[lbm_opposite(i)] + c;
        raw[i] = *loc[i];
        f[i] = ts < 0 ? 0 : raw[i];
        if (ts == LBM_MOVING_WALL) {
            lbm_real wx, wy;
            lbm__wall_u(g, s, &wx, &wy);
            f[i] += 6 * lbm_weight(i) * g->rho_wall * ((lbm_real)cx * wx + (lbm_real)cy * wy);
        }
    }
    if (x == 0 && lbm__open_edge(&g->left)) side = 0;
    else if (x == w->nx - 1 && lbm__open_edge(&g->right)) side = 1;
    else if (y == 0 && lbm__open_edge(&g->bottom)) side = 2;
    else if (y == w->ny - 1 && lbm__open_edge(&g->top)) side = 3;
    if (side >= 0) lbm__edge(w, side, x, y, raw, f, a);
    lbm__collide_cell(w, x, y, c, t, f, a);
    if (w->commit) lbm__put(loc, f, a);
}

/* One row y of a sweep: runs of plain fluid by the fast kernel, open porous and partial
   cells by lbm__cell_open, edges and the cells next to other walls by lbm__cell. */
LBM_FN void lbm__row(const lbm__sweep *w, int y, lbm__acc *a) {
    int nx = w->nx, ny = w->ny, x, xa, xb, all;
    size_t rm = (size_t)nx * (size_t)(y == 0 ? ny - 1 : y - 1);
    size_t r0 = (size_t)nx * (size_t)y;
    size_t rp = (size_t)nx * (size_t)(y == ny - 1 ? 0 : y + 1);
    if (nx < 3 || (!w->yp && (y == 0 || y == ny - 1))) {
        for (x = 0; x < nx; ++x) lbm__cell(w, x, y, a);
        return;
    }
    /* the odd step reads only a cell's own slots: with x periodic the end columns run too */
    all = w->odd && w->xp;
    xa = all ? 0 : 1;
    xb = all ? nx : nx - 1;
    if (!all) lbm__cell(w, 0, y, a);
    if (!w->type) {
        lbm__run_fast(w, 0, rm, r0, rp, xa, xb, a);
    } else {
        const unsigned char *tm = w->type + rm, *t0 = w->type + r0, *tp = w->type + rp;
        x = xa;
        while (x < xb) {
            int xl = x == 0 ? nx - 1 : x - 1, xr = x == nx - 1 ? 0 : x + 1;
            int m = lbm__walls(tm, t0, tp, xl, x, xr);
            if (m >= 0) {
                int xs = x;
                /* a run: the same walls around every cell (the odd step: any walls) */
                for (++x; x < xb; ++x) {
                    int m2 = lbm__walls(tm, t0, tp, x - 1, x, x == nx - 1 ? 0 : x + 1);
                    if (m2 < 0 || (!w->odd && m2 != m)) break;
                }
                lbm__run_fast(w, w->odd ? 0 : m, rm, r0, rp, xs, x, a);
            } else {
                if (t0[x] == LBM_PARTIAL && lbm__open3(tm, t0, tp, xl, x, xr)) {
                    int xs = x; /* a run of open partial cells, in lanes */
                    for (++x; x < xb && x - xs < LBM__PSM_LANES && t0[x] == LBM_PARTIAL; ++x)
                        if (!lbm__open3(tm, t0, tp, x - 1, x, x == nx - 1 ? 0 : x + 1)) break;
                    lbm__psm_run(w, y, rm, r0, rp, xs, x, a);
                    continue;
                }
                if (lbm__open3(tm, t0, tp, xl, x, xr)) lbm__cell_open(w, x, y, rm, r0, rp, a);
                else lbm__cell(w, x, y, a);
                ++x;
            }
        }
    }
    if (!all) lbm__cell(w, nx - 1, y, a);
}

/* ---- the step: before it writes --------------------------------------------------------- */

/* what the pre-pass found in a row (a byte per row in the work block) */
enum { LBM__ROW_WALL = 1, LBM__ROW_MOVING = 2, LBM__ROW_CHANGE = 4, LBM__ROW_PARTIAL = 8 };

/* Row y's cells as the step needs them: a known type, a porous drag in [0, 2), a partial
   cell's disk and fraction (1 when one fails: LBM_ERR_BAD_CELL_TYPE); its row flags. */
LBM_FN int lbm__scan_row(const lbm_grid *g, const unsigned char *mask, int y, unsigned char *flag) {
    size_t r = (size_t)g->nx * (size_t)y;
    const unsigned char *t = g->type + r, *m = mask + r;
    unsigned f = 0;
    int x = 0, bad = 0;
    while (x < g->nx) {
        int ty, fl;
        if (x + 8 <= g->nx) { /* eight plain fluid cells the layout has as such: nothing to see */
            uint64_t a, b;
            memcpy(&a, t + x, 8);
            memcpy(&b, m + x, 8);
            if (a == 0 && b == (uint64_t)0x0101010101010101u) {
                x += 8;
                continue;
            }
        }
        ty = t[x];
        fl = lbm__fluidlike(ty);
        if (!lbm__known_type(ty)) bad = 1;
        if (fl != m[x]) f |= LBM__ROW_CHANGE;
        if (!fl) f |= LBM__ROW_WALL;
        if (ty == LBM_MOVING_WALL) f |= LBM__ROW_MOVING;
        if (ty == LBM_PARTIAL) {
            f |= LBM__ROW_PARTIAL;
            if (!lbm__partial_ok(g, r + (size_t)x)) bad = 1;
        }
        if (ty == LBM_POROUS && !(lbm__sigma(g, r + (size_t)x) >= 0 && lbm__sigma(g, r + (size_t)x) < 2)) bad = 1;
        ++x;
    }
    *flag = (unsigned char)f;
    return bad;
}

/* Before a step: every cell checked (LBM_ERR_BAD_CELL_TYPE, nothing changed), the row
   flags set, and the layout brought up to the present cell types and edges: a cell whose
   fluid-like bit changed since the layout was made has its populations (and its
   neighbours' that stream into it) moved, one that became fluid-like widens the range
   with its populations. None of this changes a population's value. */
LBM_FN int lbm__prescan(lbm_grid *g, lbm__view *v, unsigned char *rows, lbm_real *tmp) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    lbm_real f[9];
    int y, x, bad = 0, all = 1;
    if (!g->type) {
        memset(rows, 0, (size_t)g->ny);
        for (c = 0; !g->store.mask_all && c < n; ++c)
            if (!v->mask[c]) {
                lbm__relayout(v, c, 1, 0);
                lbm__pops(v, c, f);
                lbm__widen(g, f, 9);
            }
        g->store.mask_all = 1;
    } else {
        LBM__OMP(omp parallel for schedule(static) reduction(| : bad))
        for (y = 0; y < g->ny; ++y) bad |= lbm__scan_row(g, v->mask, y, rows + y);
        if (bad) return LBM_ERR_BAD_CELL_TYPE;
        for (y = 0; y < g->ny; ++y) {
            all &= !(rows[y] & LBM__ROW_WALL);
            for (x = 0; (rows[y] & LBM__ROW_CHANGE) && x < g->nx; ++x) {
                int fl;
                c = (size_t)x + (size_t)g->nx * (size_t)y;
                fl = lbm__fluidlike(g->type[c]);
                if (fl == v->mask[c]) continue;
                lbm__relayout(v, c, fl, 0);
                if (fl) {
                    lbm__pops(v, c, f);
                    lbm__widen(g, f, 9);
                }
            }
        }
        g->store.mask_all = all;
    }
    lbm__relayout_edges(v, lbm__xperiodic(g), lbm__yperiodic(g), tmp);
    g->store.xp = v->xp;
    g->store.yp = v->yp;
    return LBM_OK;
}

/* any of rows y - 1, y, y + 1 (wrapped when y is periodic) has the row flag bit */
LBM_FN int lbm__near(const unsigned char *rows, int y, int ny, int yp, unsigned bit) {
    int d;
    for (d = -1; d <= 1; ++d) {
        int r = y + d;
        if (r < 0 || r >= ny) {
            if (!yp) continue;
            r = r < 0 ? r + ny : r - ny;
        }
        if (rows[r] & bit) return 1;
    }
    return 0;
}

/* The momentum the step exchanges with the walls (Krueger 11.2) into wf, from the state
   before it, summed over the cells and the directions in order (the order of a serial
   sweep, so that the sum does not depend on how the sweep is shared among threads).
   Returns 1 when a moving wall's label is out of range. Only rows next to a wall are
   visited. */
LBM_FN int lbm__wall_pass(const lbm_grid *g, const lbm__view *v, const unsigned char *rows, double *wf) {
    int nx = g->nx, ny = g->ny, xp = lbm__xperiodic(g), yp = lbm__yperiodic(g), x, y, i, bad = 0;
    wf[0] = wf[1] = 0;
    if (!g->type) return 0;
    for (y = 0; y < ny; ++y) {
        if (!lbm__near(rows, y, ny, yp, LBM__ROW_WALL)) continue;
        for (x = 0; x < nx; ++x) {
            size_t c = (size_t)x + (size_t)nx * (size_t)y;
            if (!lbm__fluidlike(g->type[c]) || lbm__ghost(g, x, y)) continue;
            for (i = 1; i < 9; ++i) {
                int cx = lbm_cx(i), cy = lbm_cy(i), xs = x - cx, ys = y - cy, t;
                size_t s;
                lbm_real back, val;
                if (xs < 0 || xs >= nx) {
                    if (!xp) continue;
                    xs = xs < 0 ? xs + nx : xs - nx;
                }
                if (ys < 0 || ys >= ny) {
                    if (!yp) continue;
                    ys = ys < 0 ? ys + ny : ys - ny;
                }
                s = (size_t)xs + (size_t)nx * (size_t)ys;
                t = g->type[s];
                if (lbm__fluidlike(t)) continue;
                back = *lbm__loc(v, c, lbm_opposite(i));
                val = back;
                if (t == LBM_MOVING_WALL) {
                    lbm_real wx, wy;
                    if (!lbm__wall_u(g, s, &wx, &wy)) bad = 1;
                    val += 6 * lbm_weight(i) * g->rho_wall * ((lbm_real)cx * wx + (lbm_real)cy * wy);
                }
                wf[0] -= (double)cx * ((double)back + (double)val);
                wf[1] -= (double)cy * ((double)back + (double)val);
            }
        }
    }
    return bad;
}

/* The cells of the open edges, tried in the order of a sweep, with their mass budget. */
LBM_FN void lbm__edge_pass(const lbm__sweep *w, lbm__acc *a) {
    const lbm_grid *g = w->g;
    int x, y;
    if (lbm__open_edge(&g->left) || lbm__open_edge(&g->right)) {
        for (y = 0; y < w->ny; ++y) {
            lbm__cell(w, 0, y, a);
            lbm__cell(w, w->nx - 1, y, a);
        }
    } else if (lbm__open_edge(&g->bottom) || lbm__open_edge(&g->top)) {
        for (x = 0; x < w->nx; ++x) lbm__cell(w, x, 0, a);
        for (x = 0; x < w->nx; ++x) lbm__cell(w, x, w->ny - 1, a);
    }
}

/* The cells next to a moving wall (off the open edges), tried. */
LBM_FN void lbm__moving_pass(const lbm__sweep *w, const unsigned char *rows, lbm__acc *a) {
    int x, y, i;
    if (!w->type) return;
    for (y = 0; y < w->ny; ++y) {
        if ((!w->yp && (y == 0 || y == w->ny - 1)) || !lbm__near(rows, y, w->ny, w->yp, LBM__ROW_MOVING)) continue;
        for (x = 0; x < w->nx; ++x) {
            size_t c = (size_t)x + (size_t)w->nx * (size_t)y;
            if ((!w->xp && (x == 0 || x == w->nx - 1)) || !lbm__fluidlike(w->type[c])) continue;
            for (i = 1; i < 9; ++i) {
                long s = lbm__beside(&w->v, c, i, w->xp, w->yp);
                if (s >= 0 && w->type[s] == LBM_MOVING_WALL) break;
            }
            if (i < 9) lbm__cell(w, x, y, a);
        }
    }
}

/* Bounds on the disks for the range test: the fastest a disk's surface moves, |v| +
   |omega| (|X| + |Y| + nx + ny), and the longest arm a torque can have. */
LBM_FN void lbm__disk_bounds(const lbm_grid *g, double *vs, double *arm) {
    const lbm_disks *d = g->disks;
    int q;
    *vs = 0;
    *arm = (double)g->nx + (double)g->ny;
    for (q = 0; d && q < d->n; ++q) {
        double r = fabs((double)d->x[q]) + fabs((double)d->y[q]) + (double)g->nx + (double)g->ny;
        double s = (d->vx ? fabs((double)d->vx[q]) : 0) + (d->vy ? fabs((double)d->vy[q]) : 0) +
                   (d->omega ? fabs((double)d->omega[q]) : 0) * r;
        if (r > *arm) *arm = r;
        if (s > *vs) *vs = s;
    }
}

/* 1 when no cell whose nine sources are stored populations (from fluid-like cells and
   resting walls) can fail this step (STABILITY AND FAILED STEPS): every population of
   the fluid-like cells lies in [lo, hi], lo > 0. Then such a cell gathers rho >= lo > 0,
   |j| <= rho and so |u| <= U = 3 + 2 |F| / lo (porous cells' drag included), the disks'
   surfaces move at most vs; with V = max(U, vs), every intermediate of a collision (BGK,
   TRT, Guo's terms, porous, partially saturated) is below Z = 1e5 (hi + |F|) (1 + V)^2,
   which must stay 1e4 times below the largest real (and, times the cells and the arm,
   the partial cells' sum of |force| + |torque| below the largest double); 1 / lo and
   |u|^2 <= 2 V^2 stay far from overflow and from the 1e30 of the flags. */
LBM_FN int lbm__range_safe(const lbm_grid *g, double vs, double arm) {
    double lo = g->store.lo, hi = g->store.hi, U, V, Z;
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    double F = fabs((double)g->force[0]) + fabs((double)g->force[1]);
    if (!g->store.cert || !(lo > 0) || !(hi >= lo) || !(hi <= big) || !(lo * big >= 1e6)) return 0;
    U = 3 + 2 * F / lo;
    V = U > vs ? U : vs;
    if (!(V <= 1e7)) return 0;
    Z = 1e5 * (hi + F) * (1 + V) * (1 + V);
    return Z <= 1e-4 * big && Z * (2 + 2 * arm) * (double)lbm_cells(g->nx, g->ny) <= 1e-4 * DBL_MAX;
}

/* ---- the step ------------------------------------------------------------------------- */

LBM_FN lbm__sweep lbm__sweep_of(const lbm_grid *g, const lbm__view *v, const lbm_real *oq) {
    lbm__sweep w;
    unsigned char *b = (unsigned char *)g->work;
    w.g = g;
    w.k = lbm__coll_make(g);
    w.v = *v;
    w.type = g->type;
    w.pfx = (lbm_real *)(void *)(b + lbm__part(g->nx, g->ny, LBM__P_PSM));
    w.pfy = (lbm_real *)(void *)(b + lbm__part(g->nx, g->ny, LBM__P_PSM + 1));
    w.ptq = (lbm_real *)(void *)(b + lbm__part(g->nx, g->ny, LBM__P_PSM + 2));
    w.oq = oq;
    w.nx = g->nx;
    w.ny = g->ny;
    w.xp = lbm__xperiodic(g);
    w.yp = lbm__yperiodic(g);
    w.odd = v->odd;
    w.commit = 0;
    return w;
}

/* The disks' forces and torques from the partial cells' (after a successful sweep),
   summed in the order of the cells. */
LBM_FN void lbm__disk_forces(lbm_grid *g, const lbm__sweep *w, const unsigned char *rows) {
    const lbm_disks *d = g->disks;
    int q, x, y;
    for (q = 0; q < d->n; ++q) d->fx[q] = d->fy[q] = d->torque[q] = 0;
    if (!g->type) return;
    for (y = 0; y < g->ny; ++y) {
        if (!(rows[y] & LBM__ROW_PARTIAL)) continue;
        for (x = 0; x < g->nx; ++x) {
            size_t c = (size_t)x + (size_t)g->nx * (size_t)y;
            if (g->type[c] != LBM_PARTIAL || lbm__ghost(g, x, y)) continue;
            q = g->psm_owner[c];
            d->fx[q] = (lbm_real)((double)d->fx[q] + (double)w->pfx[c]);
            d->fy[q] = (lbm_real)((double)d->fy[q] + (double)w->pfy[c]);
            d->torque[q] = (lbm_real)((double)d->torque[q] + (double)w->ptq[c]);
        }
    }
}

/* the status of a tried step (LBM_OK: write it) */
LBM_FN int lbm__sweep_status(const lbm__acc *a, int badlabel, const double *next) {
    int i;
    if (badlabel) return LBM_ERR_INVALID_ARGUMENT;
    if (a->badedge) return LBM_ERR_BAD_EDGE;
    if (a->nonfinite || !lbm__finite(a->psm_abs)) return LBM_ERR_NON_FINITE;
    if (a->neg) return LBM_ERR_UNSTABLE;
    for (i = 0; i < 6; ++i)
        if (!lbm__finite(next[i])) return LBM_ERR_NON_FINITE;
    return LBM_OK;
}

/* One fused stream-and-collide step, in place (THE STORAGE). Checks the work block, the
   parameters, edges, disks and cells first; then tries what may fail without writing
   (STABILITY AND FAILED STEPS) and writes only a step that succeeds: on failure (a status
   < 0) the populations, the budgets, steps and the disks' forces are unchanged. */
LBM_FN int lbm__ibb_step(lbm_grid *g);
LBM_FN int lbm_step(lbm_grid *g) {
    lbm__sweep w;
    lbm__view v;
    lbm__acc a;
    unsigned char *rows;
    lbm_real *edge, lo, hi;
    double next[6], wf[2], vs, arm;
    int y, st = lbm__check_views(g), badlabel, safe;
    if (st) return st;
    if (g->ibb) return lbm__ibb_step(g);
    if ((st = lbm__check_params(g)) != LBM_OK || (st = lbm__check_disks(g)) != LBM_OK) return st;
    if (g->steps == LONG_MAX) return LBM_ERR_CAPACITY;
    v = lbm__view_of(g);
    rows = (unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_ROWS);
    edge = (lbm_real *)(void *)((unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_EDGE));
    if ((st = lbm__prescan(g, &v, rows, edge)) != LBM_OK) return st;
    badlabel = lbm__wall_pass(g, &v, rows, wf);
    lbm__gather_outflow(g, &v, edge);
    w = lbm__sweep_of(g, &v, edge);
    lbm__disk_bounds(g, &vs, &arm);
    /* the trial: only the cells that add terms of their own when the range shows that no
       other cell can fail, else every cell */
    safe = lbm__range_safe(g, vs, arm);
    lbm__acc_init(&a, 1);
    if (safe) {
        lbm__edge_pass(&w, &a);
        lbm__moving_pass(&w, rows, &a);
        safe = a.psm_abs <= 0.5 * DBL_MAX;
    }
    if (!safe) {
        lbm__acc_init(&a, 1);
        for (y = 0; y < g->ny; ++y) lbm__row(&w, y, &a);
    }
    next[0] = g->outflow[0] + (a.out[0] - a.in[0]);
    next[1] = g->outflow[1] + (a.out[1] - a.in[1]);
    next[2] = g->outflow_y[0] + (a.out[2] - a.in[2]);
    next[3] = g->outflow_y[1] + (a.out[3] - a.in[3]);
    next[4] = wf[0];
    next[5] = wf[1];
    st = lbm__sweep_status(&a, badlabel, next);
    if (st) return st;
    /* the step succeeds: write it, rows shared among the threads */
    w.commit = 1;
    lo = (lbm_real)HUGE_VAL;
    hi = -(lbm_real)HUGE_VAL;
    LBM__OMP(omp parallel)
    {
        lbm__acc t;
        int yy;
        lbm__acc_init(&t, 0);
        LBM__OMP(omp for schedule(static))
        for (yy = 0; yy < g->ny; ++yy) lbm__row(&w, yy, &t);
        lbm__acc_lanes(&t);
        LBM__OMP(omp critical(lbm__range))
        {
            if (t.lo < lo) lo = t.lo;
            if (t.hi > hi) hi = t.hi;
        }
    }
    if (g->disks) lbm__disk_forces(g, &w, rows);
    g->outflow[0] = next[0];
    g->outflow[1] = next[1];
    g->outflow_y[0] = next[2];
    g->outflow_y[1] = next[3];
    g->wall_force[0] = next[4];
    g->wall_force[1] = next[5];
    g->steps += 1;
    g->store.odd = !g->store.odd;
    g->store.cert = 1;
    g->store.lo = (double)lo;
    g->store.hi = (double)hi;
    return LBM_OK;
}

/* ---- interpolated bounce-back (INTERPOLATED BOUNCE-BACK) --------------------------------- */

/* A cleared link list (no arrays, no disks), linear interpolation (order 1). */
LBM_FN lbm_ibb lbm_default_ibb(void) {
    lbm_ibb b;
    memset(&b, 0, sizeof b);
    b.order = 1;
    return b;
}

/* The wall fraction of the link from a cell at (dx, dy) from a circle's centre along c_i
   to the circle of radius r: the smallest t in [0, 1] with |(dx, dy) + t c_i| = r, from
   the ray-circle quadratic t^2 |c|^2 + 2 t (d.c) + |d|^2 - r^2 = 0 in its cancellation-free
   form t = (|d|^2 - r^2) / (sqrt((d.c)^2 - |c|^2 (|d|^2 - r^2)) - d.c). -1 when the link
   is not cut: the cell inside the circle (|d| < r), its neighbour outside (|d + c_i| >= r)
   or i not in 1..8. */
LBM_FN double lbm_ibb_fraction(double dx, double dy, int i, double r) {
    double cx = (double)lbm_cx(i), cy = (double)lbm_cy(i), a = cx * cx + cy * cy, b = dx * cx + dy * cy;
    double c0 = dx * dx + dy * dy - r * r, ex = dx + cx, ey = dy + cy, disc, t;
    if (i < 1 || i > 8 || !(c0 >= 0) || !(ex * ex + ey * ey < r * r)) return -1;
    disc = b * b - a * c0;
    t = c0 / (sqrt(disc > 0 ? disc : 0) - b); /* b < 0: the segment ends inside */
    return t < 0 ? 0 : t > 1 ? 1 : t;
}

/* The disks of a link list: arrays present, positions, velocities and spins finite, radii in
   (0, nx + ny]. */
LBM_FN int lbm__ibb_disks_ok(const lbm_grid *g, const lbm_disks *d) {
    int q;
    if (!d || d->n < 0) return LBM_ERR_INVALID_ARGUMENT;
    if (d->n > 0 && (!d->x || !d->y || !d->r || !d->fx || !d->fy || !d->torque)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < d->n; ++q) {
        if (!lbm__finite_r(d->x[q]) || !lbm__finite_r(d->y[q]) || !lbm__finite_r(d->r[q]) ||
            (d->vx && !lbm__finite_r(d->vx[q])) || (d->vy && !lbm__finite_r(d->vy[q])) ||
            (d->omega && !lbm__finite_r(d->omega[q])))
            return LBM_ERR_NON_FINITE;
        if (!(d->r[q] > 0) || !((double)d->r[q] <= (double)g->nx + (double)g->ny)) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}

/* The cells of a disk's box [X - R - 2, X + R + 2] on an axis of n cells: the first one
   (wrap it when periodic) and how many (at most n when periodic, clipped otherwise: 0, and
   first 0, for a box wholly off the axis). */
LBM_FN void lbm__ibb_span(double X, double R, int n, int periodic, long *lo, long *cnt) {
    double a = floor(X - R) - 2, b = ceil(X + R) + 2;
    if (periodic) {
        X = lbm__wrap(X, n);
        a = floor(X - R) - 2;
        b = ceil(X + R) + 2;
        *lo = (long)a;
        *cnt = b - a + 1 < (double)n ? (long)(b - a) + 1 : (long)n;
        return;
    }
    if (a < 0) a = 0;
    if (b > (double)n - 1) b = (double)n - 1;
    *lo = b >= a ? (long)a : 0; /* off the axis: none (b may be far below the range of a long) */
    *cnt = b >= a ? (long)(b - a) + 1 : 0;
}

/* box cell k of an axis from lo, wrapped when periodic */
LBM_FN int lbm__ibb_axis(long lo, long k, int n, int periodic) {
    long x = lo + k;
    if (periodic) x = ((x % n) + n) % n;
    return (int)x;
}

/* offset of a cell coordinate from a disk centre (nearest image on a periodic axis, from the
   centre wrapped: x - X itself loses x for a centre 2^53 or more away) */
LBM_FN double lbm__ibb_off(int x, double X, int n, int periodic) {
    return periodic ? lbm__nearest((double)x - lbm__wrap(X, n), n) : (double)x - X;
}

/* The offset from a disk's centre (X on an axis of n cells) of the fluid node x whose link
   along c (-1, 0 or 1) ends in the disk's cell x + c. On a periodic axis it is measured
   through the nearest image of that solid cell (then minus c), so that a disk wider than
   half the period gives each link the image that holds its solid cell. */
LBM_FN double lbm__ibb_link_off(int x, int c, double X, int n, int periodic) {
    int xs;
    if (!periodic) return (double)x - X;
    xs = x + c < 0 ? x + c + n : (x + c >= n ? x + c - n : x + c);
    return lbm__nearest((double)xs - lbm__wrap(X, n), n) - (double)c;
}

/* Links the disks can cut wherever they are: 8 per cell that can lie in a disk's ring
   r <= |x - X| < r + 3/2 (a cut link starts at |x - X| >= r and ends inside, |c_i| <= sqrt 2).
   The unit squares of those cells are disjoint and lie in the annulus from r - sqrt(2)/2 to
   r + 3/2 + sqrt(2)/2, so their number is at most its area (and at most nx ny): a bound that
   does not depend on where the disks are, so that one allocation serves moving disks. The
   size of lbm_ibb's arrays (cap) lbm_ibb_map needs; 0 for invalid disks or grid. */
LBM_FN size_t lbm_ibb_capacity(const lbm_grid *g, const lbm_disks *d) {
    double total = 0, cells;
    int q;
    if (lbm__check_views(g) || lbm__ibb_disks_ok(g, d)) return 0;
    cells = (double)lbm_cells(g->nx, g->ny);
    for (q = 0; q < d->n; ++q) {
        double R = (double)d->r[q], s = 0.70710678118654757, ri = R - s > 0 ? R - s : 0, ro = R + 1.5 + s;
        double a = ceil(3.14159265358979324 * (ro * ro - ri * ri));
        total += 8 * (a < cells ? a : cells);
    }
    return total <= (double)LONG_MAX / 2 ? (size_t)total : 0;
}

/* the surface velocity of disk q at offset (rx, ry) from its centre: v + omega x r */
LBM_FN void lbm__ibb_wall_u(const lbm_disks *d, int q, double rx, double ry, double *ux, double *uy) {
    double om = d->omega ? (double)d->omega[q] : 0;
    *ux = (d->vx ? (double)d->vx[q] : 0) - om * ry;
    *uy = (d->vy ? (double)d->vy[q] : 0) + om * rx;
}

/* A cell a disk uncovers refilled: f^eq at the mean density of its fluid-like neighbours
   (rho_wall when it has none) and the disk's surface velocity at the cell centre (0 when
   the disk is gone); returns the mass put in. */
LBM_FN double lbm__ibb_refill(lbm_grid *g, lbm__view *v, size_t c, const lbm_disks *d, int q) {
    lbm_real feq[9];
    double rho = 0, cnt = 0, ux = 0, uy = 0, m = 0;
    int i, xp = lbm__xperiodic(g), yp = lbm__yperiodic(g);
    for (i = 1; i < 9; ++i) {
        long s = lbm__beside(v, c, i, xp, yp);
        if (s >= 0 && v->mask[s]) {
            rho += lbm__rho(v, (size_t)s);
            cnt += 1;
        }
    }
    rho = cnt > 0 ? rho / cnt : (double)g->rho_wall;
    if (q >= 0 && q < d->n) {
        int x = (int)(c % (size_t)g->nx), y = (int)(c / (size_t)g->nx);
        lbm__ibb_wall_u(d, q, lbm__ibb_off(x, (double)d->x[q], g->nx, xp), lbm__ibb_off(y, (double)d->y[q], g->ny, yp),
                        &ux, &uy);
    }
    lbm_equilibrium((lbm_real)rho, (lbm_real)ux, (lbm_real)uy, feq);
    lbm__relayout(v, c, 1, 0);
    for (i = 0; i < 9; ++i) {
        *lbm__loc(v, c, i) = feq[i];
        m += (double)feq[i];
    }
    lbm__widen(g, feq, 9);
    return m;
}

/* 1 when the refill of cell c at disk q's surface velocity there (lbm__ibb_refill) is at a
   speed |ux| + |uy| <= 1, the lattice's (0 for a disk that moved far along a closed axis
   while spinning: there the equilibrium's terms, of order u^2, would cancel to garbage or
   overflow, and a refill next to it takes that as its neighbour's density) */
LBM_FN int lbm__ibb_refill_ok(const lbm_grid *g, size_t c, const lbm_disks *d, int q) {
    double ux, uy;
    int x = (int)(c % (size_t)g->nx), y = (int)(c / (size_t)g->nx);
    if (q < 0 || q >= d->n) return 1;
    lbm__ibb_wall_u(d, q, lbm__ibb_off(x, (double)d->x[q], g->nx, lbm__xperiodic(g)),
                    lbm__ibb_off(y, (double)d->y[q], g->ny, lbm__yperiodic(g)), &ux, &uy);
    return fabs(ux) + fabs(uy) <= 1;
}
/* 1 when the centre of cell c lies inside a disk (lbm_ibb_map's test, nearest image) */
LBM_FN int lbm__ibb_covered(const lbm_grid *g, size_t c, const lbm_disks *d) {
    int q, x = (int)(c % (size_t)g->nx), y = (int)(c / (size_t)g->nx);
    for (q = 0; q < d->n; ++q) {
        double ox = lbm__ibb_off(x, (double)d->x[q], g->nx, lbm__xperiodic(g));
        double oy = lbm__ibb_off(y, (double)d->y[q], g->ny, lbm__yperiodic(g)), R = (double)d->r[q];
        if (ox * ox + oy * oy < R * R) return 1;
    }
    return 0;
}

/* The disks drawn on the grid for interpolated bounce-back, and the links cut (call it
   before every lbm_step when the disks move, once when they are fixed; set g->ibb = b).
   owner (one int per cell, all -1 before the first call, kept by the caller between calls)
   says which disk a cell belongs to. Every LBM_FLUID cell whose centre lies inside a disk
   (|x - X| < r, nearest periodic image) becomes LBM_SOLID, owned by the disk, and its mass
   leaves the fluid; a cell owned by a disk that no longer covers it becomes LBM_FLUID again,
   refilled with the equilibrium at the mean density of its fluid-like neighbours and the
   disk's surface velocity there (Lallemand and Luo 2003 name this and an extrapolation; the
   equilibrium is the one that cannot overshoot). Both masses go to g->ibb_mass. Cells of
   other types under a disk are left as they are and take no part in it. Then b gets every
   link x_f -> x_f + c_i from a fluid-like cell outside a disk into a cell it owns, with the
   wall fraction q = lbm_ibb_fraction, b->disks = d; ordered by disk, then by the rows and
   columns of the disk's box from its lowest and leftmost (on a periodic axis the box of the
   wrapped centre, which continues across the edge: there the order is not that of the cell
   indices), then by direction.
   Checked first, nothing changed on failure: LBM_ERR_INVALID_ARGUMENT (NULL pointers, type not
   g->type, an owner < -1 or an owned cell that is not LBM_SOLID, a radius <= 0 or > nx + ny,
   a cell to refill at a surface speed |ux| + |uy| above 1, the lattice's: a disk moved far
   along a closed axis while spinning, or faster than any lattice flow), LBM_ERR_NON_FINITE
   (a disk's numbers), LBM_ERR_CAPACITY (b->cap < lbm_ibb_capacity(g, d)),
   LBM_ERR_BAD_CELL_TYPE, LBM_ERR_WORK_SIZE. */
LBM_FN int lbm_ibb_map(lbm_grid *g, const lbm_disks *d, unsigned char *type, int *owner, lbm_ibb *b) {
    size_t n, c, need;
    lbm__view v;
    double mass = 0;
    unsigned char *rows;
    lbm_real *edge;
    int q, i, st = lbm__check_views(g), xp, yp, covered = 0;
    if (st) return st;
    if (!d || !type || type != g->type || !owner || !b) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm__ibb_disks_ok(g, d)) != LBM_OK) return st;
    if (!b->cell || !b->dir || !b->q || !b->disk || !b->save || b->cap < 0) return LBM_ERR_INVALID_ARGUMENT;
    need = lbm_ibb_capacity(g, d);
    if (d->n > 0 && need == 0) return LBM_ERR_INVALID_ARGUMENT;
    if ((size_t)b->cap < need) return LBM_ERR_CAPACITY;
    n = lbm_cells(g->nx, g->ny);
    for (c = 0; c < n; ++c)
        if (owner[c] < -1 || (owner[c] >= 0 && type[c] != LBM_SOLID)) return LBM_ERR_INVALID_ARGUMENT;
    for (c = 0; c < n; ++c) /* the refills' speeds (the disks' test only where one is too fast) */
        if (owner[c] >= 0 && !lbm__ibb_refill_ok(g, c, d, owner[c]) && !lbm__ibb_covered(g, c, d))
            return LBM_ERR_INVALID_ARGUMENT;
    xp = lbm__xperiodic(g);
    yp = lbm__yperiodic(g);
    v = lbm__view_of(g);
    rows = (unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_ROWS);
    edge = (lbm_real *)(void *)((unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_EDGE));
    /* the layout brought up to the present types (moves no value; refuses unknown types) */
    if ((st = lbm__prescan(g, &v, rows, edge)) != LBM_OK) return st;
    /* the cells owned so far: pending, -2 - (their disk) */
    for (c = 0; c < n; ++c)
        if (owner[c] >= 0) owner[c] = -2 - owner[c];
    /* cover */
    for (q = 0; q < d->n; ++q) {
        double X = (double)d->x[q], Y = (double)d->y[q], R = (double)d->r[q];
        long x0, nxb, y0, nyb, a, bb;
        lbm__ibb_span(X, R, g->nx, xp, &x0, &nxb);
        lbm__ibb_span(Y, R, g->ny, yp, &y0, &nyb);
        for (bb = 0; bb < nyb; ++bb)
            for (a = 0; a < nxb; ++a) {
                int x = lbm__ibb_axis(x0, a, g->nx, xp), y = lbm__ibb_axis(y0, bb, g->ny, yp);
                double ox = lbm__ibb_off(x, X, g->nx, xp), oy = lbm__ibb_off(y, Y, g->ny, yp);
                c = (size_t)x + (size_t)g->nx * (size_t)y;
                if (!(ox * ox + oy * oy < R * R)) continue;
                if (owner[c] <= -2) owner[c] = q;
                else if (owner[c] == -1 && type[c] == LBM_FLUID) {
                    mass -= lbm__rho(&v, c);
                    lbm__relayout(&v, c, 0, 1);
                    type[c] = LBM_SOLID;
                    owner[c] = q;
                    covered = 1;
                }
            }
    }
    if (covered) g->store.mask_all = 0;
    /* uncover: refilled in the order of the cells */
    for (c = 0; c < n; ++c)
        if (owner[c] <= -2) {
            int old = -2 - owner[c];
            type[c] = LBM_FLUID;
            owner[c] = -1;
            mass += lbm__ibb_refill(g, &v, c, d, old);
        }
    /* the links */
    b->n = 0;
    b->disks = d;
    for (q = 0; q < d->n; ++q) {
        double X = (double)d->x[q], Y = (double)d->y[q], R = (double)d->r[q];
        long x0, nxb, y0, nyb, a, bb;
        lbm__ibb_span(X, R, g->nx, xp, &x0, &nxb);
        lbm__ibb_span(Y, R, g->ny, yp, &y0, &nyb);
        for (bb = 0; bb < nyb; ++bb)
            for (a = 0; a < nxb; ++a) {
                int x = lbm__ibb_axis(x0, a, g->nx, xp), y = lbm__ibb_axis(y0, bb, g->ny, yp);
                double ox = lbm__ibb_off(x, X, g->nx, xp), oy = lbm__ibb_off(y, Y, g->ny, yp), d2 = ox * ox + oy * oy;
                c = (size_t)x + (size_t)g->nx * (size_t)y;
                if (!lbm__fluidlike(type[c]) || d2 < R * R || !(d2 < (R + 1.5) * (R + 1.5))) continue;
                for (i = 1; i < 9; ++i) {
                    long s = lbm__beside(&v, c, i, xp, yp);
                    double t;
                    if (s < 0 || owner[s] != q) continue;
                    t = lbm_ibb_fraction(lbm__ibb_link_off(x, lbm_cx(i), X, g->nx, xp),
                                         lbm__ibb_link_off(y, lbm_cy(i), Y, g->ny, yp), i, R);
                    if (t < 0 || b->n >= b->cap) continue; /* never with cap >= need: the ring bound */
                    b->cell[b->n] = (long)c;
                    b->dir[b->n] = (unsigned char)i;
                    b->q[b->n] = (lbm_real)t;
                    b->disk[b->n] = q;
                    b->n += 1;
                }
            }
    }
    g->ibb_mass += mass;
    g->store.maps += 1;
    return LBM_OK;
}

/* The link list the step applies: arrays present, 0 <= n <= cap, order 1 or 2, the disks
   valid, every link a fluid-like cell in range, a direction 1..8 into a cell that is not
   fluid-like (nor beyond an edge), q in [0, 1], a disk in range. */
LBM_FN int lbm__ibb_check(const lbm_grid *g, const lbm_ibb *b, const lbm__view *v, long *where) {
    size_t n = lbm_cells(g->nx, g->ny);
    long k;
    if (where) *where = -1;
    int st, xp = lbm__xperiodic(g), yp = lbm__yperiodic(g);
    if (b->n < 0 || b->n > b->cap || (b->order != 1 && b->order != 2) || !g->type) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm__ibb_disks_ok(g, b->disks)) != LBM_OK) return st;
    if (b->n > 0 && (!b->cell || !b->dir || !b->q || !b->disk || !b->save)) return LBM_ERR_INVALID_ARGUMENT;
    for (k = 0; k < b->n; ++k) {
        long c = b->cell[k], s;
        int i = b->dir[k];
        if (where) *where = k;
        if (c < 0 || (size_t)c >= n || i < 1 || i > 8 || !(b->q[k] >= 0 && b->q[k] <= 1) || b->disk[k] < 0 ||
            b->disk[k] >= b->disks->n || !lbm__fluidlike(g->type[c]))
            return LBM_ERR_INVALID_ARGUMENT;
        s = lbm__beside(v, (size_t)c, i, xp, yp);
        if (s < 0 || lbm__fluidlike(g->type[s])) return LBM_ERR_INVALID_ARGUMENT;
    }
    if (where) *where = -1;
    return LBM_OK;
}

/* The population link k bounces back into its fluid cell x_f at the next step (Bouzidi,
   Firdaouss and Lallemand 2001), from the post-collision state; uw gets the wall velocity
   at the wall point x_f + q c_i. i: towards the wall, o = -i. */
LBM_FN double lbm__ibb_value(const lbm_grid *g, const lbm__view *v, const lbm_ibb *b, long k, double *uw) {
    size_t c = (size_t)b->cell[k];
    int i = b->dir[k], o = lbm_opposite(i), p = b->disk[k], xp = lbm__xperiodic(g), yp = lbm__yperiodic(g);
    int cx = lbm_cx(i), cy = lbm_cy(i), x = (int)(c % (size_t)g->nx), y = (int)(c / (size_t)g->nx);
    double q = (double)b->q[k], fi = (double)*lbm__loc(v, c, i), fo = (double)*lbm__loc(v, c, o), mw;
    const lbm_disks *d = b->disks;
    long c1 = lbm__beside(v, c, o, xp, yp), c2 = -1;
    int ok1 = c1 >= 0 && v->mask[c1], ok2 = 0;
    if (ok1) {
        c2 = lbm__beside(v, (size_t)c1, o, xp, yp);
        ok2 = c2 >= 0 && v->mask[c2];
    }
    lbm__ibb_wall_u(d, p, lbm__ibb_link_off(x, cx, (double)d->x[p], g->nx, xp) + q * cx,
                    lbm__ibb_link_off(y, cy, (double)d->y[p], g->ny, yp) + q * cy, &uw[0], &uw[1]);
    /* the moving wall's term, 2 w_i rho c_i.u_w / c_s^2 (rho: the fluid cell's density) */
    mw = 6 * (double)lbm_weight(i) * lbm__rho(v, c) * (cx * uw[0] + cy * uw[1]);
    if (b->order == 2 && q < 0.5 && ok2)
        return q * (1 + 2 * q) * fi + (1 - 4 * q * q) * (double)*lbm__loc(v, (size_t)c1, i) -
               q * (1 - 2 * q) * (double)*lbm__loc(v, (size_t)c2, i) - mw;
    if (b->order == 2 && q >= 0.5 && ok1)
        return (fi - mw) / (q * (2 * q + 1)) + (2 * q - 1) / q * fo -
               (2 * q - 1) / (2 * q + 1) * (double)*lbm__loc(v, (size_t)c1, o);
    if (q < 0.5 && ok1) return 2 * q * fi + (1 - 2 * q) * (double)*lbm__loc(v, (size_t)c1, i) - mw;
    if (q >= 0.5) return (fi - mw) / (2 * q) + (2 * q - 1) / (2 * q) * fo;
    return fi - mw; /* q < 1/2 with no fluid cell behind x_f: half-way bounce-back */
}

/* Link k's momentum exchange from its saved populations (lbm__ibb_step below): its force
   (*fx, *fy) and torque *tq on its disk, about the disk's centre, Galilean invariant
   relative to the rest state w_i rho0 */
LBM_FN void lbm__ibb_link_force(const lbm_grid *g, const lbm_ibb *b, long k, double rho0, double *fx, double *fy,
                                double *tq) {
    const lbm_disks *d = b->disks;
    size_t c = (size_t)b->cell[k];
    int i = b->dir[k], p = b->disk[k], x = (int)(c % (size_t)g->nx), y = (int)(c / (size_t)g->nx);
    double cx = (double)lbm_cx(i), cy = (double)lbm_cy(i), qq = (double)b->q[k], rest = (double)lbm_weight(i) * rho0;
    double fin = (double)b->save[2 * k] - rest, fout = (double)b->save[2 * k + 1] - rest, rx, ry, ux, uy;
    rx = lbm__ibb_link_off(x, (int)cx, (double)d->x[p], g->nx, lbm__xperiodic(g)) + qq * cx;
    ry = lbm__ibb_link_off(y, (int)cy, (double)d->y[p], g->ny, lbm__yperiodic(g)) + qq * cy;
    lbm__ibb_wall_u(d, p, rx, ry, &ux, &uy);
    *fx = (cx - ux) * fin + (cx + ux) * fout;
    *fy = (cy - uy) * fin + (cy + uy) * fout;
    *tq = rx * *fy - ry * *fx;
}
/* the links' forces and torques summed in magnitude stay below half the largest real, so
   that every disk's sum is finite in lbm_real */
LBM_FN int lbm__ibb_forces_ok(const lbm_grid *g, const lbm_ibb *b, double rho0) {
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX, sum = 0, fx, fy, tq;
    long k;
    for (k = 0; k < b->n; ++k) {
        lbm__ibb_link_force(g, b, k, rho0, &fx, &fy, &tq);
        sum += fabs(fx) + fabs(fy) + fabs(tq);
    }
    return sum <= 0.5 * big;
}

/* lbm_step with g->ibb set: the links' populations put where the half-way bounce-back of
   the step reads them, the step, and on success the disks' forces and the mass budget (on
   failure every population the links changed is put back). */
LBM_FN int lbm__ibb_step(lbm_grid *g) {
    lbm_ibb *b = g->ibb;
    const lbm_disks *d;
    lbm__view v;
    unsigned char *rows;
    lbm_real *edge;
    double mass = 0, next, wx, wy, rho0 = (double)g->rho_wall;
    long k;
    int st, q;
    if ((st = lbm__check_params(g)) != LBM_OK) return st;
    v = lbm__view_of(g);
    rows = (unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_ROWS);
    edge = (lbm_real *)(void *)((unsigned char *)g->work + lbm__part(g->nx, g->ny, LBM__P_EDGE));
    if (!g->type) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm__prescan(g, &v, rows, edge)) != LBM_OK) return st;
    if ((st = lbm__ibb_check(g, b, &v, NULL)) != LBM_OK) return st;
    d = b->disks;
    for (k = 0; k < b->n; ++k) {
        double uw[2], val = lbm__ibb_value(g, &v, b, k, uw);
        b->save[2 * k] = *lbm__loc(&v, (size_t)b->cell[k], b->dir[k]);
        b->save[2 * k + 1] = (lbm_real)val;
        if (!lbm__finite_r(b->save[2 * k + 1])) return LBM_ERR_NON_FINITE;
        mass += (double)b->save[2 * k + 1] - (double)b->save[2 * k];
    }
    next = g->ibb_mass + mass;
    if (!lbm__finite(next)) return LBM_ERR_NON_FINITE;
    /* the momentum exchanged (below) is known now: one beyond the largest real refuses the
       step before anything is written */
    if (!lbm__ibb_forces_ok(g, b, rho0)) return LBM_ERR_NON_FINITE;
    for (k = 0; k < b->n; ++k) {
        *lbm__loc(&v, (size_t)b->cell[k], b->dir[k]) = b->save[2 * k + 1];
        lbm__widen(g, b->save + 2 * k + 1, 1);
    }
    g->ibb = NULL;
    st = lbm_step(g);
    g->ibb = b;
    if (st) {
        for (k = b->n - 1; k >= 0; --k) *lbm__loc(&v, (size_t)b->cell[k], b->dir[k]) = b->save[2 * k];
        return st;
    }
    wx = g->wall_force[0];
    wy = g->wall_force[1];
    /* the momentum exchanged, Galilean invariant (Wen et al. 2014), of the populations
       relative to the rest state w_i rho0 (rho0 = g->rho_wall):
       dF = (c_i - u_w) (f_i*(x_f) - w_i rho0) + (c_i + u_w) (f_-i(x_f, t+1) - w_i rho0),
       at the wall point; and the half-way terms lbm_step's wall pass gave the links'
       solid cells, c_i 2 f_-i(x_f, t+1), taken back out of g->wall_force */
    for (q = 0; q < d->n; ++q) d->fx[q] = d->fy[q] = d->torque[q] = 0;
    for (k = 0; k < b->n; ++k) {
        int p = b->disk[k];
        double cx = (double)lbm_cx(b->dir[k]), cy = (double)lbm_cy(b->dir[k]), fx, fy, tq;
        lbm__ibb_link_force(g, b, k, rho0, &fx, &fy, &tq);
        d->fx[p] = (lbm_real)((double)d->fx[p] + fx);
        d->fy[p] = (lbm_real)((double)d->fy[p] + fy);
        d->torque[p] = (lbm_real)((double)d->torque[p] + tq);
        wx -= cx * ((double)b->save[2 * k + 1] + (double)b->save[2 * k + 1]);
        wy -= cy * ((double)b->save[2 * k + 1] + (double)b->save[2 * k + 1]);
    }
    g->wall_force[0] = wx;
    g->wall_force[1] = wy;
    g->ibb_mass = next;
    return LBM_OK;
}

/* ---- sources -------------------------------------------------------------------------- */

/* the rest-equilibrium increments of an amount m: w_i m, with f_0's taking m minus
   the other eight (so that the nine sum to m in the floating type) */
LBM_FN void lbm__source_parts(lbm_real m, lbm_real *a0, lbm_real *a1, lbm_real *a5) {
    *a1 = m * (lbm_real)(1.0 / 9.0);
    *a5 = m * (lbm_real)(1.0 / 36.0);
    *a0 = m - (4 * *a1 + 4 * *a5);
}
/* the increments of an amount m added to the nine populations f */
LBM_FN void lbm__source_add(lbm_real m, lbm_real *const *f) {
    lbm_real a0, a1, a5;
    int i;
    lbm__source_parts(m, &a0, &a1, &a5);
    *f[0] += a0;
    for (i = 1; i <= 4; ++i) *f[i] += a1;
    for (i = 5; i <= 8; ++i) *f[i] += a5;
}

/* the increments a0, a1, a5 of lbm__source_add added to the nine populations at loc,
   the range [*lo, *hi] widened by the values they leave (as lbm__widen, in the order of
   i; written out, so that the places and the range stay in registers) */
#define LBM__SOURCE_WIDEN1(i, a)                                                           \
    do {                                                                                   \
        lbm_real y_ = *loc[i] + (a);                                                       \
        double x_ = (double)y_;                                                            \
        *loc[i] = y_;                                                                      \
        if (x_ < l) l = x_;                                                                \
        if (x_ > h) h = x_;                                                                \
    } while (0)
LBM_FN void lbm__source_widen(lbm_real *const *loc, lbm_real a0, lbm_real a1, lbm_real a5, double *lo, double *hi) {
    double l = *lo, h = *hi;
    LBM__SOURCE_WIDEN1(0, a0);
    LBM__SOURCE_WIDEN1(1, a1);
    LBM__SOURCE_WIDEN1(2, a1);
    LBM__SOURCE_WIDEN1(3, a1);
    LBM__SOURCE_WIDEN1(4, a1);
    LBM__SOURCE_WIDEN1(5, a5);
    LBM__SOURCE_WIDEN1(6, a5);
    LBM__SOURCE_WIDEN1(7, a5);
    LBM__SOURCE_WIDEN1(8, a5);
    *lo = l;
    *hi = h;
}
/* lbm__source_widen at the places of cell c = x + nx y (lbm__locs_at), each place used
   as it is found: the natural layout or a cell the layout takes as non-fluid-like, and
   an odd-layout cell off the edges, without an array of places */
#define LBM__SOURCE_WIDEN_P(p, a)                                                          \
    do {                                                                                   \
        lbm_real *p_ = (p);                                                                \
        lbm_real y_ = *p_ + (a);                                                           \
        double x_ = (double)y_;                                                            \
        *p_ = y_;                                                                          \
        if (x_ < l) l = x_;                                                                \
        if (x_ > h) h = x_;                                                                \
    } while (0)
#define LBM__ODD_P(i, o, off) (m[c + (off)] ? s[i] + (c + (off)) : s[o] + c)
LBM_FN void lbm__source_widen_at(const lbm__view *v, size_t c, int x, int y, lbm_real a0, lbm_real a1, lbm_real a5,
                                 double *lo, double *hi) {
    lbm_real *loc[9];
    lbm_real *const *s = v->s;
    const unsigned char *m = v->mask;
    double l = *lo, h = *hi;
    if (!v->odd || !m[c]) {
        LBM__SOURCE_WIDEN_P(s[0] + c, a0);
        LBM__SOURCE_WIDEN_P(s[1] + c, a1);
        LBM__SOURCE_WIDEN_P(s[2] + c, a1);
        LBM__SOURCE_WIDEN_P(s[3] + c, a1);
        LBM__SOURCE_WIDEN_P(s[4] + c, a1);
        LBM__SOURCE_WIDEN_P(s[5] + c, a5);
        LBM__SOURCE_WIDEN_P(s[6] + c, a5);
        LBM__SOURCE_WIDEN_P(s[7] + c, a5);
        LBM__SOURCE_WIDEN_P(s[8] + c, a5);
    } else if (x > 0 && x < v->nx - 1 && y > 0 && y < v->ny - 1) {
        size_t nx = (size_t)v->nx;
        LBM__SOURCE_WIDEN_P(s[0] + c, a0);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(1, 3, 1), a1);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(2, 4, nx), a1);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(3, 1, -(size_t)1), a1);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(4, 2, -nx), a1);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(5, 7, nx + 1), a5);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(6, 8, nx - 1), a5);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(7, 5, -nx - 1), a5);
        LBM__SOURCE_WIDEN_P(LBM__ODD_P(8, 6, -nx + 1), a5);
    } else {
        lbm__locs_at(v, c, x, y, loc);
        lbm__source_widen(loc, a0, a1, a5, &l, &h);
    }
    *lo = l;
    *hi = h;
}
#undef LBM__ODD_P
#undef LBM__SOURCE_WIDEN_P
#undef LBM__SOURCE_WIDEN1

/* lbm_add_mass for n (size_t) sources, applied in their order (a cell named twice takes
   both). A result that would not be finite is found before anything changes: surely
   none when the populations named and the sum of |dm| are far below the largest real,
   else each cell's sources are tried on a copy first. walked: the cells are lbm_release's
   (in range and fluid-like by construction), and an amount that is not finite is
   found by the budget g->added it leaves (the same status, nothing changed). */
LBM_FN int lbm__add_mass(lbm_grid *g, size_t n, const long *cell, const lbm_real *dm, int walked) {
    lbm__view v;
    lbm_real *loc[9], f[9], *pf[9];
    size_t nc, k, j, pc = 0;
    double added, sum = 0, top = 0, lo, hi, big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    int i, known, px = 0, py = 0, st = lbm__check_views(g);
    if (st) return st;
    if (n > 0 && (!cell || !dm)) return LBM_ERR_INVALID_ARGUMENT;
    nc = lbm_cells(g->nx, g->ny);
    for (k = 0; !walked && k < n; ++k) {
        if (cell[k] < 0 || (size_t)cell[k] >= nc || !lbm__fluidlike(lbm__type(g, (size_t)cell[k])))
            return LBM_ERR_INVALID_ARGUMENT;
        if (!lbm__finite_r(dm[k])) return LBM_ERR_NON_FINITE;
    }
    v = lbm__view_of(g);
    added = g->added;
    /* the largest |population| named: from the range when it is known and covers the cell
       (the cells the layout has as fluid-like), else read */
    known = g->store.cert && lbm__finite(g->store.lo) && lbm__finite(g->store.hi);
    if (known) top = fabs(g->store.lo) > fabs(g->store.hi) ? fabs(g->store.lo) : fabs(g->store.hi);
    for (k = 0; k < n; ++k) {
        lbm_real a0, a1, a5;
        lbm__source_parts(dm[k], &a0, &a1, &a5);
        added += (double)a0 + 4.0 * (double)a1 + 4.0 * (double)a5;
        sum += fabs((double)dm[k]);
        if (known && v.mask[cell[k]]) continue;
        lbm__locs(&v, (size_t)cell[k], loc);
        for (i = 0; i < 9; ++i) {
            double x = fabs((double)*loc[i]);
            if (!(x < HUGE_VAL)) top = HUGE_VAL; /* NaN too */
            else if (x > top) top = x;
        }
    }
    if (!lbm__finite(added)) return LBM_ERR_NON_FINITE;
    for (i = 0; i < 9; ++i) pf[i] = &f[i];
    for (k = 0; !(top + 2 * sum <= 0.25 * big) && k < n; ++k) {
        for (j = 0; j < k && cell[j] != cell[k]; ++j) continue;
        if (j < k) continue; /* this cell was tried with its first source */
        lbm__pops(&v, (size_t)cell[k], f);
        for (j = k; j < n; ++j)
            if (cell[j] == cell[k]) lbm__source_add(dm[j], pf);
        for (i = 0; i < 9; ++i)
            if (!lbm__finite_r(f[i])) return LBM_ERR_NON_FINITE;
    }
    /* each source added, and the range widened by the values it leaves (a cell's last
       source leaves its final values in it; every value is finite, as tested above) */
    lo = g->store.lo;
    hi = g->store.hi;
    for (k = 0; k < n; ++k) {
        size_t c = (size_t)cell[k];
        lbm_real a0, a1, a5;
        /* the coordinates from the previous source's when c is that cell or the next in
           its row (a source list runs along rows), else by one division */
        if (k > 0 && c == pc + 1 && px + 1 < v.nx) ++px;
        else if (!(k > 0 && c == pc)) {
            px = (int)(c % (size_t)v.nx);
            py = (int)(c / (size_t)v.nx);
        }
        pc = c;
        lbm__source_parts(dm[k], &a0, &a1, &a5);
        lbm__source_widen_at(&v, c, px, py, a0, a1, a5, &lo, &hi);
    }
    g->store.lo = lo;
    g->store.hi = hi;
    g->added = added;
    return LBM_OK;
}

/* Adds dm[k] at fluid-like cell cell[k] (k < n) as the rest equilibrium w_i dm (see
   MASS BOOKKEEPING), counted in g->added. Every index and amount is checked and the
   result tested first: on failure (LBM_ERR_INVALID_ARGUMENT, LBM_ERR_NON_FINITE)
   the populations and g->added are unchanged. */
LBM_FN int lbm_add_mass(lbm_grid *g, int n, const long *cell, const lbm_real *dm) {
    if (n < 0) return LBM_ERR_INVALID_ARGUMENT;
    return lbm__add_mass(g, (size_t)n, cell, dm, 0);
}

/* ---- coupling particles and gas ------------------------------------------------------ */

/* A walk over the neighbourhood of one disk (see COUPLING PARTICLES AND GAS): the
   cells of its box, row by row, each row from left to right (as a scan of the whole
   box would give them), that are fluid-like, not fully covered, and whose centre lies
   within R = r + reach of the disk's centre (X, Y: wrapped into the box on periodic
   axes; the distance taken from the unwrapped index, so the nearest image). A user
   loops over the rows ja..jb of the box, takes each row's run of cells within R
   (lbm__nb_row) and each cell's weight (lbm__nb_weight). */
typedef struct lbm__nb {
    const unsigned char *type; /* the grid's (NULL: every cell LBM_FLUID) */
    const lbm_real *frac;      /* psm_frac */
    double X, Y, R;
    int ia, ib, ja, jb, nx, ny;
} lbm__nb;

/* the walk of disk (X, Y, R) on grid g: rows ja..jb, none (jb < ja) when the box is empty */
LBM_FN void lbm__nb_start(lbm__nb *it, const lbm_grid *g, double X, double Y, double R) {
    int xp = lbm__xperiodic(g), yp = lbm__yperiodic(g);
    it->type = g->type;
    it->frac = g->psm_frac;
    it->X = xp ? lbm__wrap(X, g->nx) : X;
    it->Y = yp ? lbm__wrap(Y, g->ny) : Y;
    it->R = R;
    it->nx = g->nx;
    it->ny = g->ny;
    it->ia = it->ja = 0;
    it->ib = it->jb = -1;
    if (!lbm__cell_range(it->X, R, g->nx, xp, &it->ia, &it->ib) ||
        !lbm__cell_range(it->Y, R, g->ny, yp, &it->ja, &it->jb))
        it->jb = it->ja - 1;
}

/* cell (i, j) (unwrapped indices) within R: every cell is tested by this one expression */
LBM_FN int lbm__nb_in(const lbm__nb *it, int i, int j) {
    double dx = i - it->X, dy = j - it->Y;
    return !(dx * dx + dy * dy > it->R * it->R);
}

/* The run [*i0, *i1] (unwrapped columns; *i0 > *i1 when empty) of the box's row j
   within R. The chord |i - X| <= sqrt(R^2 - dy^2) + 1 holds it (a cell farther out
   fails the test by a margin far beyond rounding; with R > 1e6 the whole box row is
   searched), and the test is made only from the chord's ends inwards: dx^2 + dy^2 as
   computed, each operation rounded monotonically, does not decrease as i moves away
   from X on either side, so the cells between the first and the last that pass pass
   too (the same cells as testing each). The search starts at floor(a) and ceil(b) of the
   chord's ends a, b, clamped to the box (a cell a whole cell beyond either is out by a
   margin of 2 sqrt(h2) + 1 in dx^2, far beyond rounding). */
LBM_FN void lbm__nb_row(const lbm__nb *it, int j, int *i0, int *i1) {
    double dy = j - it->Y, h2 = it->R * it->R - dy * dy, w;
    int lo = it->ia, hi = it->ib;
    if (it->R <= 1e6) {
        if (h2 < 0) {
            *i0 = lo;
            *i1 = lo - 1;
            return;
        }
        w = sqrt(h2);
        lo = (int)(it->X - w); /* floor(a), a within the box's reach of int */
        lo -= lo > it->X - w;
        hi = (int)(it->X + w); /* ceil(b) */
        hi += hi < it->X + w;
        lo = lo < it->ia ? it->ia : lo > it->ib + 1 ? it->ib + 1 : lo;
        hi = hi > it->ib ? it->ib : hi < it->ia - 1 ? it->ia - 1 : hi;
    }
    while (lo <= hi && !lbm__nb_in(it, lo, j)) ++lo;
    while (hi > lo && !lbm__nb_in(it, hi, j)) --hi;
    *i0 = lo;
    *i1 = hi;
}

/* an index of a box on an axis of n cells, into [0, n) (boxes span one period at most) */
LBM_FN int lbm__axis(int i, int n) { return i < 0 ? i + n : i >= n ? i - n : i; }

/* 1 with *w = 1 - eps when cell c belongs to the walk (fluid-like, not fully covered) */
LBM_FN int lbm__nb_weight(const lbm__nb *it, size_t c, double *w) {
    int t = it->type ? (int)it->type[c] : LBM_FLUID;
    double e;
    if (t == LBM_FLUID || t == LBM_POROUS) { /* eps = 0 */
        *w = 1;
        return 1;
    }
    if (t != LBM_PARTIAL) return 0;
    e = (double)it->frac[c];
    if (!(e < 1)) return 0;
    *w = 1 - e;
    return 1;
}

/* The fluid-like cell holding the point (X, Y) (nearest cell centre), if any. */
LBM_FN int lbm__centre_cell(const lbm_grid *g, double X, double Y, size_t *cell) {
    double fi, fj;
    if (lbm__xperiodic(g)) X = lbm__wrap(X, g->nx);
    if (lbm__yperiodic(g)) Y = lbm__wrap(Y, g->ny);
    fi = floor(X + 0.5);
    fj = floor(Y + 0.5);
    if (lbm__xperiodic(g) && fi >= g->nx) fi = 0;
    if (lbm__yperiodic(g) && fj >= g->ny) fj = 0;
    if (!(fi >= 0 && fi < g->nx && fj >= 0 && fj < g->ny)) return 0;
    *cell = (size_t)fi + (size_t)g->nx * (size_t)fj;
    return lbm__fluidlike(lbm__type(g, *cell));
}

/* The common checks of lbm_release and lbm_sample: the grid, the disk arrays, a
   finite reach >= 0, and psm_frac wherever a cell is LBM_PARTIAL. */
LBM_FN int lbm__check_coupling(const lbm_grid *g, const lbm_disks *d, lbm_real reach) {
    int st = lbm__check_views(g);
    if (st) return st;
    if (!d || d->n < 0 || (d->n > 0 && (!d->x || !d->y || !d->r))) return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(reach)) return LBM_ERR_NON_FINITE;
    if (!(reach >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    if (g->type && !g->psm_frac) {
        size_t n = lbm_cells(g->nx, g->ny), c;
        for (c = 0; c < n; ++c)
            if (g->type[c] == LBM_PARTIAL) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}
/* disk q's centre and radius: finite (LBM_ERR_NON_FINITE), radius >= 0 */
LBM_FN int lbm__check_disk(const lbm_disks *d, int q) {
    if (!lbm__finite_r(d->x[q]) || !lbm__finite_r(d->y[q]) || !lbm__finite_r(d->r[q])) return LBM_ERR_NON_FINITE;
    return d->r[q] >= 0 ? LBM_OK : LBM_ERR_INVALID_ARGUMENT;
}

/* Entries the source list of lbm_release needs at most for these disks on this grid,
   wherever they sit: per disk the cells of its box (2 (r + reach) + 6 a side, at most
   the grid's). 0 for invalid arguments or a count beyond size_t. */
LBM_FN size_t lbm_release_capacity(const lbm_grid *g, const lbm_disks *d, lbm_real reach) {
    size_t sum = 0;
    int q;
    if (!g || lbm_cells(g->nx, g->ny) == 0 || !d || d->n < 0 || (d->n > 0 && !d->r) || !(reach >= 0) ||
        !lbm__finite_r(reach))
        return 0;
    for (q = 0; q < d->n; ++q) {
        double side = floor(2 * ((double)d->r[q] + (double)reach)) + 6;
        size_t bx, by;
        if (!(side >= 0) || !lbm__finite(side)) return 0;
        bx = side < g->nx ? (size_t)side : (size_t)g->nx;
        by = side < g->ny ? (size_t)side : (size_t)g->ny;
        if (bx * by > ((size_t)-1) - sum) return 0;
        sum += bx * by;
    }
    return sum;
}

/* Appends disk (X, Y, R)'s share of an amount to the source list (cell, dm; *m used
   of cap): its neighbourhood's cells in proportion to their weights, or the centre
   cell. Returns a status. */
LBM_FN int lbm__release_one(const lbm_grid *g, double X, double Y, double R, lbm_real amount, long *cell,
                            lbm_real *dm, size_t cap, size_t *m) {
    size_t count = 0, c, k, k0 = *m, mm = *m;
    double w = 0, ws = 0;
    int j, i, i1, xo;
    lbm__nb it;
    lbm__nb_start(&it, g, X, Y, R);
    xo = it.ia < 0 || it.ib >= it.nx; /* the box's columns wrap */
    for (j = it.ja; j <= it.jb; ++j) {
        size_t row = (size_t)it.nx * (size_t)lbm__axis(j, it.ny);
        for (lbm__nb_row(&it, j, &i, &i1); i <= i1; ++i) {
            c = row + (size_t)(xo ? lbm__axis(i, it.nx) : i);
            if (!lbm__nb_weight(&it, c, &w)) continue;
            if (mm >= cap) return LBM_ERR_CAPACITY;
            /* the weight kept in dm when lbm_real holds it exactly */
            if (sizeof(lbm_real) == sizeof(double)) dm[mm] = (lbm_real)w;
            cell[mm++] = (long)c;
            ws += w;
            ++count;
        }
    }
    *m = mm;
    if (count == 0) {
        if (!lbm__centre_cell(g, X, Y, &c)) return LBM_ERR_NO_FLUID;
        if (*m >= cap) return LBM_ERR_CAPACITY;
        cell[*m] = (long)c;
        dm[(*m)++] = amount;
        return LBM_OK;
    }
    /* each cell's share, its weight as the walk took it (kept in dm, or taken again) */
    for (k = k0; k < mm; ++k) {
        if (sizeof(lbm_real) == sizeof(double)) w = (double)dm[k];
        else lbm__nb_weight(&it, (size_t)cell[k], &w);
        dm[k] = (lbm_real)((double)amount * w / ws);
    }
    return LBM_OK;
}

/* Each disk's released gas into the fluid: amount[q] (lattice mass; 0: disk q releases
   nothing; negative: it takes gas back) spread over disk q's neighbourhood (cells
   within r_q + reach) in proportion to the weights 1 - eps, as one lbm_add_mass (rest
   equilibrium, counted in g->added). cell[] and dm[] (cap entries each, at least
   lbm_release_capacity(g, d, reach); scratch, their contents undefined after the call)
   hold the source list. On failure nothing in the grid changes: LBM_ERR_NON_FINITE (an
   amount, centre or radius of a releasing disk, or the result), LBM_ERR_NO_FLUID (a
   releasing disk with no fluid cell within reach nor at its centre),
   LBM_ERR_CAPACITY (cap too small), LBM_ERR_INVALID_ARGUMENT. */
LBM_FN int lbm_release(lbm_grid *g, const lbm_disks *d, lbm_real reach, const lbm_real *amount, long *cell,
                       lbm_real *dm, size_t cap) {
    size_t m = 0;
    int q, st = lbm__check_coupling(g, d, reach);
    if (st) return st;
    if (!amount || (d->n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < d->n; ++q) {
        if (amount[q] == 0) continue;
        if (!lbm__finite_r(amount[q])) return LBM_ERR_NON_FINITE;
        if ((st = lbm__check_disk(d, q)) != LBM_OK) return st;
    }
    for (q = 0; q < d->n; ++q) {
        if (amount[q] == 0) continue;
        st = lbm__release_one(g, (double)d->x[q], (double)d->y[q], (double)d->r[q] + (double)reach, amount[q], cell, dm,
                              cap, &m);
        if (st) return st;
    }
    return lbm__add_mass(g, m, cell, dm, 1);
}

/* The gas next to each disk: excess[q] = the weighted mean of rho - rho0 over disk
   q's neighbourhood (the cells and weights of lbm_release; the cell at its centre
   when there is none; 0 when that is not fluid either), for the disks with active[q]
   != 0 (active NULL: all); the others get 0. Densities are summed in double, the
   background rho0 taken off cell by cell (the excess of a nearly uniform gas keeps
   its digits). Nothing is written when the checks of lbm_release fail. A mean that is
   not finite in lbm_real (rho0 or the densities near the largest real) gives
   LBM_ERR_NON_FINITE with every excess[q] set to 0 (the output is written in one pass,
   as lbm_get_stats zeroes its own on failure). */
/* lbm_sample_keep's record, in the caller's block (lbm_hood_bytes; each part at a multiple of
   LBM__ALIGN): a head (what it was made with), per disk where its neighbourhood was walked
   and which entries hold it, and the entries, a slot of the disk's box (lbm_release_capacity's
   count) per disk. */
typedef struct lbm__hood_head {
    unsigned long magic, maps; /* maps: the grid's count of type and fraction changes */
    const void *work, *type, *frac;
    double reach;
    int nx, ny, n;
} lbm__hood_head;
typedef struct lbm__hood_disk {
    double x, y, r, ws; /* the centre and radius walked, the sum of the weights */
    size_t at, count;   /* its entries at .. at + count - 1 (count 0: none kept) */
} lbm__hood_disk;
typedef struct lbm__hood_entry {
    long cell;
    double w;
} lbm__hood_entry;
#define LBM__HOOD_MAGIC 0x6c626d68UL

/* One disk's sample (lbm_sample): the weighted mean of rho - rho0 over the neighbourhood of
   (X, Y) within R, or at the centre cell; 0 when neither has a fluid-like cell. keep (NULL:
   none) takes each cell and weight walked, *kept their count and *ws the weights' sum (0 and
   0 for the centre cell or none). */
LBM_FN double lbm__sample_one(const lbm_grid *g, const lbm__view *v, double X, double Y, double R, lbm_real rho0,
                              lbm__hood_entry *keep, size_t *kept, double *ws_out) {
    double acc = 0, ws = 0, w = 0;
    size_t count = 0, c;
    int j, i, i1, xo;
    lbm__nb it;
    lbm__nb_start(&it, g, X, Y, R);
    xo = it.ia < 0 || it.ib >= it.nx; /* the box's columns wrap */
    for (j = it.ja; j <= it.jb; ++j) {
        int y = lbm__axis(j, it.ny);
        size_t row = (size_t)it.nx * (size_t)y;
        for (lbm__nb_row(&it, j, &i, &i1); i <= i1; ++i) {
            int x = xo ? lbm__axis(i, it.nx) : i;
            c = row + (size_t)x;
            if (!lbm__nb_weight(&it, c, &w)) continue;
            acc += w * (lbm__rho_at(v, c, x, y) - (double)rho0);
            ws += w;
            if (keep) {
                keep[count].cell = (long)c;
                keep[count].w = w;
            }
            ++count;
        }
    }
    if (kept) {
        *kept = count;
        *ws_out = ws;
    }
    if (count == 0 && lbm__centre_cell(g, X, Y, &c)) {
        acc += 1.0 * (lbm__rho(v, c) - (double)rho0);
        ws = 1;
        count = 1;
    }
    return count > 0 && ws > 0 ? acc / ws : 0;
}
LBM_FN int lbm_sample(const lbm_grid *g, const lbm_disks *d, lbm_real reach, lbm_real rho0,
                      const unsigned char *active, lbm_real *excess) {
    lbm__view v;
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    int q, bad = 0, st = lbm__check_coupling(g, d, reach);
    if (st) return st;
    if (d->n > 0 && !excess) return LBM_ERR_INVALID_ARGUMENT;
    v = lbm__view_of(g);
    if (!lbm__finite_r(rho0)) return LBM_ERR_NON_FINITE;
    for (q = 0; q < d->n; ++q)
        if ((!active || active[q]) && (st = lbm__check_disk(d, q)) != LBM_OK) return st;
    /* each disk on its own (threads share the disks; each writes its own excess) */
    LBM__OMP(omp parallel for schedule(dynamic, 32) reduction(| : bad))
    for (q = 0; q < d->n; ++q) {
        double m;
        if (active && !active[q]) {
            excess[q] = 0;
            continue;
        }
        m = lbm__sample_one(g, &v, (double)d->x[q], (double)d->y[q], (double)d->r[q] + (double)reach, rho0, NULL,
                            NULL, NULL);
        bad |= !(fabs(m) <= big);
        excess[q] = (lbm_real)m;
    }
    if (bad) {
        for (q = 0; q < d->n; ++q) excess[q] = 0;
        return LBM_ERR_NON_FINITE;
    }
    return LBM_OK;
}

/* Entries of a disk's slot in lbm_sample_keep's record: its box's cells (as
   lbm_release_capacity counts them); 0 when that is not finite. */
LBM_FN size_t lbm__hood_slot(const lbm_grid *g, double r, double reach) {
    double t = 2 * (r + reach), side = t >= 0 && t < 1e15 ? (double)(long long)t + 6 : floor(t) + 6;
    size_t bx, by;
    if (!(side >= 0) || !lbm__finite(side)) return 0;
    bx = side < g->nx ? (size_t)side : (size_t)g->nx;
    by = side < g->ny ? (size_t)side : (size_t)g->ny;
    return bx * by;
}
/* byte offset of the record's disks (k = 0), entries (1) and its length (2), for n disks
   and slots entries in all; 0 for a length beyond size_t */
LBM_FN size_t lbm__hood_part(int n, size_t slots, int k) {
    size_t o = lbm__round_up(sizeof(lbm__hood_head)), dsk = (size_t)n * sizeof(lbm__hood_disk);
    if (k == 0) return o;
    if (slots > ((size_t)-1) / 4 / sizeof(lbm__hood_entry) || dsk > ((size_t)-1) / 4) return 0;
    o += lbm__round_up(dsk);
    if (k == 1) return o;
    return o + lbm__round_up(slots * sizeof(lbm__hood_entry));
}
/* Bytes of the block lbm_sample_keep records these disks' neighbourhoods in, for their
   radii and this reach (16 bytes a cell of lbm_release_capacity's count and 48 a disk);
   0 for the arguments lbm_release_capacity refuses. */
LBM_FN size_t lbm_hood_bytes(const lbm_grid *g, const lbm_disks *d, lbm_real reach) {
    size_t cap = lbm_release_capacity(g, d, reach);
    if (cap == 0 && !(g && lbm_cells(g->nx, g->ny) > 0 && d && d->n == 0 && reach >= 0 && lbm__finite_r(reach)))
        return 0;
    return lbm__hood_part(d->n, cap, 2);
}

/* lbm_sample, to the bit, and each active disk's neighbourhood (its cells and weights as the
   walk takes them) recorded in hood (hood_bytes at least lbm_hood_bytes(g, d, reach), aligned
   to a double), so that lbm_release_kept can release into it without walking it again. The
   record holds while the disks keep their centres and radii and the grid its types and
   fractions: lbm_attach, lbm_psm_map, lbm_psm_update, lbm_ibb_map and lbm_cover_cell end it
   (lbm_release_kept then walks, as lbm_release does), and so would a host writing type or
   psm_frac itself, which lbm_release_kept cannot tell: sample with lbm_sample_keep after such
   a write. Statuses and outputs as lbm_sample's, and LBM_ERR_WORK_SIZE (hood missing or
   short), LBM_ERR_INVALID_ARGUMENT (hood not aligned to a double), with nothing written;
   after LBM_ERR_NON_FINITE the record is empty. */
LBM_FN int lbm_sample_keep(const lbm_grid *g, const lbm_disks *d, lbm_real reach, lbm_real rho0,
                           const unsigned char *active, lbm_real *excess, void *hood, size_t hood_bytes) {
    lbm__view v;
    lbm__hood_head h;
    lbm__hood_disk *hd;
    lbm__hood_entry *he;
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    size_t slots = 0, at = 0, need;
    int q, bad = 0, st = lbm__check_coupling(g, d, reach);
    if (st) return st;
    if (d->n > 0 && !excess) return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(rho0)) return LBM_ERR_NON_FINITE;
    for (q = 0; q < d->n; ++q)
        if ((!active || active[q]) && (st = lbm__check_disk(d, q)) != LBM_OK) return st;
    for (q = 0; q < d->n; ++q) { /* a slot for each active disk */
        size_t k;
        if (active && !active[q]) continue;
        k = lbm__hood_slot(g, (double)d->r[q], (double)reach);
        if (k == 0 || k > ((size_t)-1) - slots) return LBM_ERR_WORK_SIZE;
        slots += k;
    }
    need = lbm__hood_part(d->n, slots, 2);
    if (!hood || need == 0 || hood_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)hood % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    v = lbm__view_of(g);
    hd = (lbm__hood_disk *)(void *)((unsigned char *)hood + lbm__hood_part(d->n, slots, 0));
    he = (lbm__hood_entry *)(void *)((unsigned char *)hood + lbm__hood_part(d->n, slots, 1));
    for (q = 0; q < d->n; ++q) {
        hd[q].at = at;
        hd[q].count = 0;
        if (!active || active[q]) at += lbm__hood_slot(g, (double)d->r[q], (double)reach);
    }
    /* each disk on its own, into its own slot (threads share the disks) */
    LBM__OMP(omp parallel for schedule(dynamic, 32) reduction(| : bad))
    for (q = 0; q < d->n; ++q) {
        lbm__hood_disk *k = hd + q;
        double m;
        if (active && !active[q]) {
            excess[q] = 0;
            continue;
        }
        k->x = (double)d->x[q];
        k->y = (double)d->y[q];
        k->r = (double)d->r[q];
        m = lbm__sample_one(g, &v, k->x, k->y, k->r + (double)reach, rho0, he + k->at, &k->count, &k->ws);
        bad |= !(fabs(m) <= big);
        excess[q] = (lbm_real)m;
    }
    memset(&h, 0, sizeof h);
    if (bad) {
        memcpy(hood, &h, sizeof h);
        for (q = 0; q < d->n; ++q) excess[q] = 0;
        return LBM_ERR_NON_FINITE;
    }
    h.magic = LBM__HOOD_MAGIC;
    h.maps = g->store.maps;
    h.work = g->work;
    h.type = g->type;
    h.frac = g->psm_frac;
    h.reach = (double)reach;
    h.nx = g->nx;
    h.ny = g->ny;
    h.n = d->n;
    memcpy(hood, &h, sizeof h);
    return LBM_OK;
}

/* the record in hood when it holds for this grid, these disks and this reach (its head
   read), else NULL */
LBM_FN const unsigned char *lbm__hood_holds(const lbm_grid *g, const lbm_disks *d, lbm_real reach, const void *hood,
                                            size_t hood_bytes) {
    lbm__hood_head h;
    double r = (double)reach;
    if (!hood || hood_bytes < sizeof h || (uintptr_t)hood % sizeof(double) != 0) return NULL;
    memcpy(&h, hood, sizeof h);
    if (h.magic != LBM__HOOD_MAGIC || h.maps != g->store.maps || h.work != g->work ||
        h.type != (const void *)g->type || h.frac != (const void *)g->psm_frac || h.nx != g->nx || h.ny != g->ny ||
        h.n != d->n || memcmp(&h.reach, &r, sizeof r) != 0 || hood_bytes < lbm__hood_part(d->n, 0, 1))
        return NULL;
    return (const unsigned char *)hood;
}

/* lbm_release, to the bit, taking each releasing disk's cells and weights from
   lbm_sample_keep's record (hood, hood_bytes) when it holds them: made with this reach on
   this grid, with no change of types or fractions since (lbm_sample_keep), the disk at the
   same centre and radius; the others (and all, with hood NULL or a record that does not
   hold) walked as lbm_release walks them. Statuses as lbm_release's; nothing in the grid
   changes on failure. */
LBM_FN int lbm_release_kept(lbm_grid *g, const lbm_disks *d, lbm_real reach, const lbm_real *amount, long *cell,
                            lbm_real *dm, size_t cap, const void *hood, size_t hood_bytes) {
    const unsigned char *rec;
    const lbm__hood_disk *hd = NULL;
    const lbm__hood_entry *he = NULL;
    size_t m = 0, k, nc;
    int q, st = lbm__check_coupling(g, d, reach);
    if (st) return st;
    if (!amount || (d->n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    nc = lbm_cells(g->nx, g->ny);
    for (q = 0; q < d->n; ++q) {
        if (amount[q] == 0) continue;
        if (!lbm__finite_r(amount[q])) return LBM_ERR_NON_FINITE;
        if ((st = lbm__check_disk(d, q)) != LBM_OK) return st;
    }
    if ((rec = lbm__hood_holds(g, d, reach, hood, hood_bytes)) != NULL) {
        hd = (const lbm__hood_disk *)(const void *)(rec + lbm__hood_part(d->n, 0, 0));
        he = (const lbm__hood_entry *)(const void *)(rec + lbm__hood_part(d->n, 0, 1));
    }
    for (q = 0; q < d->n; ++q) {
        double x = (double)d->x[q], y = (double)d->y[q], r = (double)d->r[q];
        if (amount[q] == 0) continue;
        if (hd && hd[q].count > 0 && !memcmp(&hd[q].x, &x, sizeof x) && !memcmp(&hd[q].y, &y, sizeof y) &&
            !memcmp(&hd[q].r, &r, sizeof r) && hood_bytes >= lbm__hood_part(d->n, hd[q].at + hd[q].count, 2)) {
            /* the kept cells, each its share as lbm__release_one takes it (a cell that is
               not fluid-like, as after a host's own write to type, and the disk is walked) */
            const lbm__hood_entry *e = he + hd[q].at;
            size_t m0 = m;
            for (k = 0; k < hd[q].count; ++k) {
                if (e[k].cell < 0 || (size_t)e[k].cell >= nc || !lbm__fluidlike(lbm__type(g, (size_t)e[k].cell)))
                    break;
                if (m >= cap) return LBM_ERR_CAPACITY;
                cell[m] = e[k].cell;
                dm[m++] = (lbm_real)((double)amount[q] * e[k].w / hd[q].ws);
            }
            if (k == hd[q].count) continue;
            m = m0;
        }
        st = lbm__release_one(g, x, y, r + (double)reach, amount[q], cell, dm, cap, &m);
        if (st) return st;
    }
    return lbm__add_mass(g, m, cell, dm, 1);
}

/* Turns fluid-like cell `cell` into LBM_SOLID (a wall advancing over it; type must be
   g->type): its mass minus `drop` goes to the fluid-like cell `to` as a source
   (counted in g->added), its whole mass (sum of its populations) to g->removed, so
   that the budget closes; its populations become 0. drop is the part the host takes
   out of the fluid (e.g. the ambient density, so that only the excess is kept).
   Nothing is changed on failure (LBM_ERR_INVALID_ARGUMENT: an index out of range,
   cell == to, either not fluid-like, type not g->type; LBM_ERR_NON_FINITE). */
LBM_FN int lbm_cover_cell(lbm_grid *g, unsigned char *type, long cell, long to, lbm_real drop) {
    lbm__view v;
    size_t n;
    double rho, removed;
    lbm_real ex;
    int st = lbm__check_views(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    if (!type || type != g->type || cell < 0 || to < 0 || (size_t)cell >= n || (size_t)to >= n || cell == to ||
        !lbm__fluidlike(type[cell]) || !lbm__fluidlike(type[to]))
        return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(drop)) return LBM_ERR_NON_FINITE;
    v = lbm__view_of(g);
    rho = lbm__rho(&v, (size_t)cell);
    removed = g->removed + rho;
    ex = (lbm_real)(rho - (double)drop);
    if (!lbm__finite(removed)) return LBM_ERR_NON_FINITE;
    st = lbm__add_mass(g, 1, &to, &ex, 0);
    if (st) return st;
    /* the cell's populations become 0 and the layout takes it as solid from now on */
    lbm__relayout(&v, (size_t)cell, 0, 1);
    type[cell] = LBM_SOLID;
    g->store.mask_all = 0;
    g->store.maps += 1;
    g->removed = removed;
    return LBM_OK;
}

/* ---- read-back ------------------------------------------------------------------------ */

/* The nine populations f[0..8] of cell c after the last step (post-collision, in the
   order of i of THE LATTICE AND THE COLLISION), wherever the layout keeps them; a step
   leaves 0 in a cell that is not fluid-like. LBM_ERR_INVALID_ARGUMENT for a cell out of
   range or a NULL f. */
LBM_FN int lbm_populations(const lbm_grid *g, long c, lbm_real *f) {
    lbm__view v;
    int st = lbm__check_views(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= lbm_cells(g->nx, g->ny)) return LBM_ERR_INVALID_ARGUMENT;
    v = lbm__view_of(g);
    lbm__pops(&v, (size_t)c, f);
    return LBM_OK;
}

/* rho, ux, uy per cell (any may be NULL). Fluid cells: rho = sum f, rho u = sum c f - F/2
   (f post-collision); solid cells: rho = 0 and the wall velocity. */
LBM_FN int lbm_moments(const lbm_grid *g, lbm_real *rho, lbm_real *ux, lbm_real *uy) {
    lbm__view v;
    size_t n, c;
    int st = lbm__check_views(g);
    if (st) return st;
    n = lbm_cells(g->nx, g->ny);
    v = lbm__view_of(g);
    for (c = 0; c < n; ++c) {
        int t = lbm__type(g, c);
        lbm_real r = 0, jx = 0, jy = 0;
        if (lbm__fluidlike(t)) {
            int i;
            lbm_real den = t == LBM_POROUS ? 1 - (lbm_real)0.5 * lbm__sigma(g, c) : 1, f[9];
            lbm__pops(&v, c, f);
            for (i = 0; i < 9; ++i) {
                r += f[i];
                jx += (lbm_real)lbm_cx(i) * f[i];
                jy += (lbm_real)lbm_cy(i) * f[i];
            }
            jx = (jx - (lbm_real)0.5 * g->force[0]) / (r * den);
            jy = (jy - (lbm_real)0.5 * g->force[1]) / (r * den);
        } else if (t == LBM_MOVING_WALL) {
            lbm__wall_u(g, c, &jx, &jy);
        }
        if (rho) rho[c] = r;
        if (ux) ux[c] = jx;
        if (uy) uy[c] = jy;
    }
    return LBM_OK;
}

/* the force (and its torque about (px, py)) of one link from fluid cell (x, y) along
   c_i into wall cell s of label k: c_i (2 f_i*(x) - 6 w_i rho_w c_i.u_w) */
LBM_FN void lbm__link_force(const lbm_grid *g, const lbm__view *v, int x, int y, int i, size_t s, int k, lbm_real *fx,
                            lbm_real *fy, lbm_real *torque, const lbm_real *px, const lbm_real *py) {
    int cx = lbm_cx(i), cy = lbm_cy(i);
    double val = 2 * (double)*lbm__loc(v, (size_t)x + (size_t)g->nx * (size_t)y, i), dfx, dfy;
    if (lbm__type(g, s) == LBM_MOVING_WALL) {
        lbm_real wx, wy;
        lbm__wall_u(g, s, &wx, &wy);
        val -= 6 * (double)lbm_weight(i) * (double)g->rho_wall * (cx * (double)wx + cy * (double)wy);
    }
    dfx = cx * val;
    dfy = cy * val;
    fx[k] = (lbm_real)((double)fx[k] + dfx);
    fy[k] = (lbm_real)((double)fy[k] + dfy);
    if (torque) {
        double rx = x + 0.5 * cx - (px ? (double)px[k] : 0), ry = y + 0.5 * cy - (py ? (double)py[k] : 0);
        if (lbm__xperiodic(g)) rx = lbm__nearest(rx, g->nx);
        if (lbm__yperiodic(g)) ry = lbm__nearest(ry, g->ny);
        torque[k] = (lbm_real)((double)torque[k] + (rx * dfy - ry * dfx));
    }
}

/* 1 when the 8 type bytes at t hold a cell that is not fluid-like */
LBM_FN int lbm__chunk_walls(const unsigned char *t) {
    uint64_t u;
    int j, m = 0;
    memcpy(&u, t, 8);
    if (u == 0) return 0; /* eight plain fluid cells */
    for (j = 0; j < 8; ++j) m |= !lbm__fluidlike_bit(t[j]);
    return m;
}

/* Chunk b (8 cells, the last one shorter) of row y: 1 when it holds a cell that is not
   fluid-like */
LBM_FN int lbm__chunk_walls_at(const lbm_grid *g, int y, int b) {
    const unsigned char *t = g->type + (size_t)g->nx * (size_t)y;
    int x0 = 8 * b, x, m = 0;
    if (x0 + 8 <= g->nx) return lbm__chunk_walls(t + x0);
    for (x = x0; x < g->nx; ++x) m |= !lbm__fluidlike_bit(t[x]);
    return m;
}

/* 1 when row y (-1: none) holds a cell that is not fluid-like */
LBM_FN int lbm__row_walls(const lbm_grid *g, int y) {
    int b, nb = (g->nx + 7) / 8;
    if (y < 0) return 0;
    for (b = 0; b < nb; ++b)
        if (lbm__chunk_walls_at(g, y, b)) return 1;
    return 0;
}

/* Links of fluid cell (x, y) into labelled walls, in the order of i. */
LBM_FN void lbm__cell_links(const lbm_grid *g, const lbm__view *v, int x, int y, lbm_real *fx, lbm_real *fy,
                            lbm_real *torque, const lbm_real *px, const lbm_real *py) {
    int i, k;
    for (i = 1; i < 9; ++i) {
        int xs = x + lbm_cx(i), ys = y + lbm_cy(i);
        size_t s;
        if (xs < 0 || xs >= g->nx) {
            if (!lbm__xperiodic(g)) continue;
            xs = xs < 0 ? xs + g->nx : xs - g->nx;
        }
        if (ys < 0 || ys >= g->ny) {
            if (!lbm__yperiodic(g)) continue;
            ys = ys < 0 ? ys + g->ny : ys - g->ny;
        }
        s = (size_t)xs + (size_t)g->nx * (size_t)ys;
        if (lbm__fluidlike(lbm__type(g, s)) || (k = g->obstacle[s]) < 0) continue;
        lbm__link_force(g, v, x, y, i, s, k, fx, fy, torque, px, py);
    }
}

/* Force (and torque) of the fluid on every labelled obstacle, by half-way bounce-back
   momentum exchange (Ladd 1994, Krueger 11.2) on the current state f (post-collision):
   each link from a fluid cell x to a wall cell x + c_i of label k gives obstacle k
       dF = c_i (f_i*(x) + f_-i(x, t+1)) = c_i (2 f_i*(x) - 6 w_i rho_w c_i.u_w),
   u_w the wall cell's velocity (0 for LBM_SOLID), acting at the link's mid-point
   x + c_i/2; torque[k] (may be NULL) is taken about (px[k], py[k]) (NULL: the point
   (0, 0)), with the nearest periodic image of each link. It is the momentum the next
   lbm_step exchanges, so with every wall cell labelled the sum over k is the
   wall_force that step reports (in steady flow: any step's). Labels come from
   g->obstacle (required), k in [0, g->n_obstacles); a wall cell with a label
   outside [-1, n_obstacles) (LBM_ERR_INVALID_ARGUMENT) or a point px, py that is not
   finite (LBM_ERR_NON_FINITE) is refused and fx, fy, torque are then left as they
   were; otherwise they are overwritten. Besides the links it reads the type bytes, 8 cells
   at a time: a fluid cell can have a link only when a cell of its 3 x 3 neighbourhood is
   not fluid-like, so a row is looked at cell by cell only in the chunks of 8 columns
   beside a chunk of rows y - 1, y, y + 1 that holds such a cell; the links are taken in
   the order of the cells and of i, as a scan of every cell takes them. */
LBM_FN int lbm_obstacle_forces(const lbm_grid *g, lbm_real *fx, lbm_real *fy, lbm_real *torque, const lbm_real *px,
                               const lbm_real *py) {
    lbm__view v;
    size_t n, c;
    int st = lbm__check_views(g), k, x, y, nb, rw[3] = {0, 0, 0}, rw0 = 0;
    if (st) return st;
    v = lbm__view_of(g);
    if (!g->obstacle || g->n_obstacles < 0 || (g->n_obstacles > 0 && (!fx || !fy))) return LBM_ERR_INVALID_ARGUMENT;
    if ((px == NULL) != (py == NULL)) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells(g->nx, g->ny);
    if (g->type) {
        for (c = 0; c < n; ++c) {
            if (c + 8 <= n && !lbm__chunk_walls(g->type + c)) { c += 7; continue; }
            if (!lbm__fluidlike(g->type[c]) && (g->obstacle[c] < -1 || g->obstacle[c] >= g->n_obstacles))
                return LBM_ERR_INVALID_ARGUMENT;
        }
    }
    for (k = 0; torque && px && k < g->n_obstacles; ++k)
        if (!lbm__finite_r(px[k]) || !lbm__finite_r(py[k])) return LBM_ERR_NON_FINITE;
    for (k = 0; k < g->n_obstacles; ++k) {
        fx[k] = fy[k] = 0;
        if (torque) torque[k] = 0;
    }
    if (!g->type) return LBM_OK; /* all fluid: no links */
    nb = (g->nx + 7) / 8;
    for (y = 0; y < g->ny; ++y) {
        int b, dy, near = 0, prev = 0, cur = 0, next;
        int ys[3];
        for (dy = -1; dy <= 1; ++dy) { /* the rows y - 1, y, y + 1 (-1: none) */
            int yy = y + dy;
            if (yy < 0 || yy >= g->ny) yy = lbm__yperiodic(g) ? (yy < 0 ? yy + g->ny : yy - g->ny) : -1;
            ys[dy + 1] = yy;
        }
        /* whether each of the three rows has walls, each row tested once per call */
        if (y == 0) {
            rw[0] = lbm__row_walls(g, ys[0]);
            rw[1] = lbm__row_walls(g, ys[1]);
            rw0 = rw[1];
        } else {
            rw[0] = rw[1];
            rw[1] = rw[2];
        }
        rw[2] = y + 1 == g->ny && ys[2] == 0 ? rw0 : lbm__row_walls(g, ys[2]);
        if (!rw[0] && !rw[1] && !rw[2]) continue;
        for (dy = 0; dy < 3; ++dy) if (!rw[dy]) ys[dy] = -1; /* a row without walls adds none */
        /* walls in chunk b of the three rows: cur; the chunks beside it: prev, next */
        for (b = 0; b < nb + 1; ++b) {
            next = 0;
            if (b < nb)
                for (dy = 0; dy < 3; ++dy) next |= ys[dy] >= 0 && lbm__chunk_walls_at(g, ys[dy], b);
            if (b == 0) {
                cur = next;
                continue;
            }
            /* chunk b - 1: its cells can have links when it or a chunk beside it has walls
               (the first and last chunks are beside each other when x is periodic) */
            near = cur || prev || (b < nb ? next : 0);
            if (!near && lbm__xperiodic(g) && nb > 1) {
                if (b - 1 == 0) {
                    int last = 0;
                    for (dy = 0; dy < 3; ++dy) last |= ys[dy] >= 0 && lbm__chunk_walls_at(g, ys[dy], nb - 1);
                    near = last;
                }
                if (b - 1 == nb - 1) {
                    int first = 0;
                    for (dy = 0; dy < 3; ++dy) first |= ys[dy] >= 0 && lbm__chunk_walls_at(g, ys[dy], 0);
                    near = first;
                }
            }
            if (near) {
                int x1 = 8 * b < g->nx ? 8 * b : g->nx;
                for (x = 8 * (b - 1); x < x1; ++x)
                    if (lbm__fluidlike(g->type[(size_t)x + (size_t)g->nx * (size_t)y]) && !lbm__ghost(g, x, y))
                        lbm__cell_links(g, &v, x, y, fx, fy, torque, px, py);
            }
            prev = cur;
            cur = next;
        }
    }
    return LBM_OK;
}

/* Neumaier's compensated sum: s + comp holds the running sum to ~ one rounding */
LBM_FN void lbm__sum_add(double *s, double *comp, double v) {
    double t = *s + v;
    if (fabs(*s) >= fabs(v)) *comp += (*s - t) + v;
    else *comp += (v - t) + *s;
    *s = t;
}

/* Everything a host reads back about the fluid: the mass (sum of every population of
   the fluid-like cells, compensated: correct to about one rounding of the result
   however many cells are summed; +inf when it overflows), the density range, the
   largest speed and its Mach number, tau and nu. On failure *s is zeroed. */
LBM_FN int lbm_get_stats(const lbm_grid *g, lbm_stats *s) {
    lbm__view v;
    size_t n, c;
    int st = lbm__check_views(g), halo;
    double u2max = 0, comp = 0;
    if (!s) return LBM_ERR_INVALID_ARGUMENT;
    s->mass = s->rho_min = s->rho_max = s->u_max = s->mach = s->tau = s->nu = 0;
    if (st) return st;
    s->rho_min = HUGE_VAL;
    s->rho_max = -HUGE_VAL;
    n = lbm_cells(g->nx, g->ny);
    v = lbm__view_of(g);
    halo = lbm__halo_edge(&g->left) || lbm__halo_edge(&g->right) || lbm__halo_edge(&g->bottom) || lbm__halo_edge(&g->top);
    for (c = 0; c < n; ++c) {
        double r = 0, jx = 0, jy = 0, u2, den;
        lbm_real f[9];
        int i, t = lbm__type(g, c);
        if (!lbm__fluidlike(t) || (halo && lbm__ghost(g, (int)(c % (size_t)g->nx), (int)(c / (size_t)g->nx)))) continue;
        den = t == LBM_POROUS ? 1 - 0.5 * (double)lbm__sigma(g, c) : 1;
        lbm__pops(&v, c, f);
        for (i = 0; i < 9; ++i) {
            double fi = (double)f[i];
            r += fi;
            jx += lbm_cx(i) * fi;
            jy += lbm_cy(i) * fi;
            lbm__sum_add(&s->mass, &comp, fi);
        }
        if (r < s->rho_min) s->rho_min = r;
        if (r > s->rho_max) s->rho_max = r;
        jx = (jx - 0.5 * (double)g->force[0]) / (r * den);
        jy = (jy - 0.5 * (double)g->force[1]) / (r * den);
        u2 = jx * jx + jy * jy;
        if (!(u2 <= u2max)) u2max = u2; /* NaN propagates */
    }
    /* on overflow the compensation is inf - inf: report the sum (inf), not NaN */
    if (lbm__finite(s->mass)) s->mass += comp;
    s->u_max = sqrt(u2max);
    s->mach = s->u_max / sqrt(LBM_CS2);
    s->tau = (double)g->tau;
    s->nu = LBM_CS2 * ((double)g->tau - 0.5);
    return LBM_OK;
}

/* ---- status text ------------------------------------------------------------------ */

LBM_FN const char *lbm_status_message(int status) {
    switch (status) {
#define LBM__CASE(name, value, text) case value: return #name ": " text;
        LBM__STATUS_LIST(LBM__CASE)
#undef LBM__CASE
    default: return "unknown lbm status";
    }
}

/* ==== D3Q19: the gas in 3D (THE 3D GAS in the doc block) ================================== */

/* kinds of face of a 3D grid (lbm_face3d.kind) */
enum { LBM_FACE_PERIODIC = 0, LBM_FACE_WALL = 1, LBM_FACE_OUTFLOW = 2 };

#define LBM__Q3 19    /* velocities of D3Q19 */
#define LBM__PAD3 192 /* bytes after each of the 19 population arrays: 19 x 192 < 4096 */

/* one face of a 3D grid: periodic (with its opposite face) or a half-way bounce-back
   wall half a cell beyond the boundary cells, moving with the velocity u (tangential) */
typedef struct lbm_face3d {
    int kind;                     /* LBM_FACE_PERIODIC, LBM_FACE_WALL or LBM_FACE_OUTFLOW */
    lbm_real u[3];                /* WALL: the wall's velocity (0: at rest) */
} lbm_face3d;

/* spheres (lbm_psm_map3d, lbm_step3d): plain arrays of n values each, lattice units, the
   centre of cell (i, j, k) at (i, j, k) */
typedef struct lbm_spheres3d {
    int n;                                 /* number of spheres */
    const lbm_real *x, *y, *z, *r;         /* centres and radii */
    const lbm_real *vx, *vy, *vz;          /* velocities (NULL: 0) */
    const lbm_real *wx, *wy, *wz;          /* angular velocities (NULL: 0) */
    lbm_real *fx, *fy, *fz;                /* out: hydrodynamic force on each sphere and */
    lbm_real *tx, *ty, *tz;                /* torque about its centre, last successful step */
} lbm_spheres3d;

/* how the 3D populations are stored (kept by the calls; not for the host to set) */
typedef struct lbm__store3d {
    int odd;                      /* 1: the odd layout (after an odd number of steps) */
    int per[3];                   /* the periodicity of x, y, z the odd layout was made for */
    int cert;                     /* 1: every population of a fluid-like cell lies in [lo, hi] */
    double lo, hi;
} lbm__store3d;

typedef struct lbm_grid3d {
    int nx, ny, nz;               /* cells; cell index c = x + nx (y + ny z) */
    void *work;                   /* the work block (caller's, lbm_work_bytes3d bytes) */
    size_t work_bytes;            /* its length */
    const unsigned char *type;    /* LBM_FLUID / LBM_SOLID / LBM_PARTIAL per cell; NULL: all fluid */
    int collision;                /* LBM_BGK or LBM_TRT */
    lbm_real tau;                 /* relaxation time, > 1/2; nu = (tau - 1/2)/3 */
    lbm_real magic;               /* TRT Lambda (default 1/4; 3/16: walls exactly half-way) */
    lbm_real force[3];            /* body force density, Guo's scheme; |force| < 1 each */
    lbm_real rho_wall;            /* density in a moving face wall's term (default 1), > 0 */
    lbm_face3d face[6];           /* x = 0, x = nx - 1, y = 0, y = ny - 1, z = 0, z = nz - 1 */
    /* partially saturated cells (LBM_PARTIAL), set by lbm_psm_map3d */
    const lbm_spheres3d *spheres; /* the spheres whose forces the step returns */
    const lbm_real *psm_frac;     /* solid fraction per cell, in [0, 1] */
    const int *psm_owner;         /* sphere covering each LBM_PARTIAL cell */
    int psm_weight;               /* LBM_PSM_B_TAU (default) or LBM_PSM_B_EPS */
    /* budgets, in double, updated by successful calls only */
    double added;                 /* mass added by lbm_add_mass3d, cumulative */
    double removed;               /* mass of the cells lbm_cover_cell3d covered, cumulative */
    double outflow[6];            /* net mass out through each LBM_FACE_OUTFLOW face, cumulative */
    double wall_force[3];         /* force of the fluid on the solid cells and face walls, last step */
    long steps;                   /* successful steps */
    lbm__store3d store;           /* how the populations are stored (THE 3D GAS; kept by the
                                     calls, not for the host to set) */
} lbm_grid3d;

/* ---- sizes, defaults, attach -------------------------------------------------------------- */

/* nx ny nz, or 0 when a size is not positive or the grid is too large to index with a
   long cell number and to size in bytes (the work block's 19 population arrays and the
   open faces' scratch) */
LBM_FN size_t lbm_cells3d(int nx, int ny, int nz) {
    size_t n;
    if (nx <= 0 || ny <= 0 || nz <= 0) return 0;
    if ((size_t)nx > ((size_t)-1) / 4096 / (size_t)ny) return 0;
    n = (size_t)nx * (size_t)ny;
    if (n > ((size_t)-1) / 4096 / sizeof(lbm_real) / (size_t)nz) return 0;
    n *= (size_t)nz;
    return n <= (size_t)LONG_MAX ? n : 0;
}

LBM_FN size_t lbm__stride3d(size_t n) { return lbm__round_up(n * sizeof(lbm_real)) + LBM__PAD3; }

/* The parts of the 3D work block, in this order: the 19 population arrays, the layout's
   fluid-like byte per cell, a byte per row of x, and 5 reals per cell of each of the six
   faces (what an open face's cells pull from inside, gathered before a step). Byte
   offset of part k (LBM__P3_END: the length); 0 for an invalid size. */
enum { LBM__P3_MASK = 0, LBM__P3_ROWS = 1, LBM__P3_FACES = 2, LBM__P3_END = 3 };
LBM_FN size_t lbm__part3d(int nx, int ny, int nz, int k) {
    size_t n = lbm_cells3d(nx, ny, nz), o, faces;
    if (n == 0) return 0;
    /* lbm_cells3d keeps 4096 n sizeof(lbm_real) below SIZE_MAX: nothing here wraps */
    faces = 2 * ((size_t)ny * (size_t)nz + (size_t)nx * (size_t)nz + (size_t)nx * (size_t)ny);
    o = LBM__Q3 * lbm__stride3d(n);
    if (k > LBM__P3_MASK) o += lbm__round_up(n);
    if (k > LBM__P3_ROWS) o += lbm__round_up((size_t)ny * (size_t)nz);
    if (k > LBM__P3_FACES) o += lbm__round_up(5 * faces * sizeof(lbm_real));
    return o;
}

/* Bytes of the work block of an nx x ny x nz grid (THE 3D GAS): one set of 19
   population arrays, streamed in place, a byte per cell, a byte per row of x and 5 reals
   per face cell. 0 for an invalid size (lbm_cells3d). */
LBM_FN size_t lbm_work_bytes3d(int nx, int ny, int nz) { return lbm__part3d(nx, ny, nz, LBM__P3_END); }

/* No spheres (n = 0, every array NULL). */
LBM_FN lbm_spheres3d lbm_default_spheres3d(void) {
    lbm_spheres3d s;
    memset(&s, 0, sizeof s);
    return s;
}

/* Cleared (no cells, no work block, no spheres, budgets 0), then: BGK, tau = 1,
   Lambda = 1/4, rho_wall = 1, every face periodic. */
LBM_FN lbm_grid3d lbm_default_grid3d(void) {
    lbm_grid3d g;
    memset(&g, 0, sizeof g);
    g.collision = LBM_BGK;
    g.tau = 1;
    g.magic = (lbm_real)0.25;
    g.rho_wall = 1;
    return g;
}

/* Sets nx, ny, nz and type (NULL: all fluid; lbm_psm_map3d writes it, so give the same
   array there) after checking g->work and g->work_bytes and lays the populations out in
   the natural order; no populations set yet (lbm_init_*3d). Nothing is written on
   failure: LBM_ERR_INVALID_ARGUMENT for a NULL g, a bad size or a block not aligned to a
   double, LBM_ERR_WORK_SIZE for a missing or short block. */
LBM_FN void lbm__fresh3d(lbm_grid3d *g);
LBM_FN int lbm_attach3d(lbm_grid3d *g, int nx, int ny, int nz, const unsigned char *type) {
    size_t need = lbm_work_bytes3d(nx, ny, nz);
    if (!g || need == 0) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    g->type = type;
    lbm__fresh3d(g);
    return LBM_OK;
}

LBM_FN int lbm__check_views3d(const lbm_grid3d *g) {
    size_t need;
    if (!g) return LBM_ERR_INVALID_ARGUMENT;
    need = lbm_work_bytes3d(g->nx, g->ny, g->nz);
    if (need == 0 || (g->store.odd != 0 && g->store.odd != 1)) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    return LBM_OK;
}

/* population array i (the physical array: which population of which cell it holds
   depends on the layout, lbm__at3d) */
LBM_FN lbm_real *lbm__pop3d(const lbm_grid3d *g, int i) {
    size_t n = lbm_cells3d(g->nx, g->ny, g->nz);
    return (lbm_real *)(void *)((char *)g->work + (size_t)i * lbm__stride3d(n));
}
LBM_FN unsigned char *lbm__mask3d(const lbm_grid3d *g) {
    return (unsigned char *)g->work + lbm__part3d(g->nx, g->ny, g->nz, LBM__P3_MASK);
}
LBM_FN unsigned char *lbm__rows3d(const lbm_grid3d *g) {
    return (unsigned char *)g->work + lbm__part3d(g->nx, g->ny, g->nz, LBM__P3_ROWS);
}
LBM_FN lbm_real *lbm__faces3d(const lbm_grid3d *g) {
    return (lbm_real *)(void *)((unsigned char *)g->work + lbm__part3d(g->nx, g->ny, g->nz, LBM__P3_FACES));
}
LBM_FN int lbm__type3d(const lbm_grid3d *g, size_t c) { return g->type ? (int)g->type[c] : LBM_FLUID; }
LBM_FN int lbm__fluidlike3d(int t) { return t == LBM_FLUID || t == LBM_PARTIAL; }

/* ---- the lattice D3Q19 --------------------------------------------------------------------- */

/* c_i + 1 in two bits per direction; -i: the odd directions pair with the next one */
LBM_FN int lbm_cx3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x1548889549u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int lbm_cy3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x895609495u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int lbm_cz3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x20a0954955u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int lbm_opposite3d(int i) { return (unsigned)i < 19u && i > 0 ? (i & 1 ? i + 1 : i - 1) : 0; }
LBM_FN lbm_real lbm_weight3d(int i) {
    return i == 0 ? (lbm_real)(1.0 / 3.0) : i <= 6 ? (lbm_real)(1.0 / 18.0) : (lbm_real)(1.0 / 36.0);
}

/* the 18 moving directions in pairs (i, i + 1 = -i): c_i.a written as an expression of
   the components of a (AX, AY, AZ), so that no product by 0 or 1 is computed */
#define LBM__D3Q19_PAIRS(P, AX, AY, AZ)                                                     \
    P(1, AX, (lbm_real)(1.0 / 18.0)) P(3, AY, (lbm_real)(1.0 / 18.0))                      \
    P(5, AZ, (lbm_real)(1.0 / 18.0)) P(7, AX + AY, (lbm_real)(1.0 / 36.0))                 \
    P(9, AX - AY, (lbm_real)(1.0 / 36.0)) P(11, AX + AZ, (lbm_real)(1.0 / 36.0))           \
    P(13, AX - AZ, (lbm_real)(1.0 / 36.0)) P(15, AY + AZ, (lbm_real)(1.0 / 36.0))          \
    P(17, AY - AZ, (lbm_real)(1.0 / 36.0))

#define LBM__EQ3(i, CU, W)                                                                   \
    {                                                                                        \
        lbm_real cu_ = CU;                                                                   \
        feq[i] = (W) * rho * (1 + 3 * cu_ + (lbm_real)4.5 * cu_ * cu_ - usq);                \
        feq[i + 1] = (W) * rho * (1 - 3 * cu_ + (lbm_real)4.5 * cu_ * cu_ - usq);            \
    }
/* f_i^eq(rho, u) of the 19 directions into feq[0..18] */
LBM_FN void lbm_equilibrium3d(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz, lbm_real *feq) {
    const lbm_real usq = (lbm_real)1.5 * (ux * ux + uy * uy + uz * uz);
    feq[0] = (lbm_real)(1.0 / 3.0) * rho * (1 - usq);
    LBM__D3Q19_PAIRS(LBM__EQ3, ux, uy, uz)
}
#undef LBM__EQ3

/* ---- the 3D storage: one population set, streamed in place (THE 3D GAS) -------------------- */

/* component a (0: x, 1: y, 2: z) of c_i */
LBM_FN int lbm__c3d(int a, int i) { return a == 0 ? lbm_cx3d(i) : a == 1 ? lbm_cy3d(i) : lbm_cz3d(i); }

/* the cell c + c_i, wrapped on the axes per[] marks periodic; -1 beyond another face */
LBM_FN long lbm__beside3d(const lbm_grid3d *g, size_t c, int i, const int *per) {
    long nx = g->nx, ny = g->ny, nz = g->nz, r = (long)(c / (size_t)nx);
    long x = (long)(c % (size_t)nx) + lbm_cx3d(i), y = r % ny + lbm_cy3d(i), z = r / ny + lbm_cz3d(i);
    if (x < 0 || x >= nx) {
        if (!per[0]) return -1;
        x = x < 0 ? x + nx : x - nx;
    }
    if (y < 0 || y >= ny) {
        if (!per[1]) return -1;
        y = y < 0 ? y + ny : y - ny;
    }
    if (z < 0 || z >= nz) {
        if (!per[2]) return -1;
        z = z < 0 ? z + nz : z - nz;
    }
    return x + nx * (y + ny * z);
}

/* Where population i of cell c of the current state is kept (the one accessor every
   reader and writer of a 3D cell's populations goes through): array i at c in the
   natural layout (even parity) and, in either layout, for a cell the layout takes as
   solid; in the odd layout array -i at the cell c + c_i the population has streamed to,
   or array i at c where c + c_i is solid or lies beyond a face that is not periodic. A
   caller that writes through it widens the step's range with what it wrote
   (lbm__touch3d). */
LBM_FN lbm_real *lbm__at3d(const lbm_grid3d *g, size_t c, int i) {
    const unsigned char *m = lbm__mask3d(g);
    long d;
    if (!g->store.odd || i == 0 || !m[c]) return lbm__pop3d(g, i) + c;
    d = lbm__beside3d(g, c, i, g->store.per);
    return d >= 0 && m[d] ? lbm__pop3d(g, lbm_opposite3d(i)) + d : lbm__pop3d(g, i) + c;
}

/* the 19 populations of cell c in natural order (lbm__at3d for every i) */
LBM_FN void lbm__pops3d(const lbm_grid3d *g, size_t c, lbm_real *f) {
    int i;
    for (i = 0; i < LBM__Q3; ++i) f[i] = *lbm__at3d(g, c, i);
}

/* loc[i] = lbm__at3d(g, c, i) for every i, with the block's layout and the cell's
   coordinates worked out once (the coupling reads and writes every cell of every
   sphere's neighbourhood) */
LBM_FN void lbm__locs3d(const lbm_grid3d *g, size_t c, lbm_real **loc) {
    size_t n = lbm_cells3d(g->nx, g->ny, g->nz), stride = lbm__stride3d(n), nx = (size_t)g->nx, ny = (size_t)g->ny;
    size_t x = c % nx, y = (c / nx) % ny, z = c / nx / ny;
    char *base = (char *)g->work;
    const unsigned char *m = lbm__mask3d(g);
    int i;
    if (!g->store.odd || !m[c]) {
        for (i = 0; i < LBM__Q3; ++i) loc[i] = (lbm_real *)(void *)(base + (size_t)i * stride) + c;
        return;
    }
    if (x < 1 || x + 2 > nx || y < 1 || y + 2 > ny || z < 1 || z + 2 > (size_t)g->nz) {
        for (i = 0; i < LBM__Q3; ++i) loc[i] = lbm__at3d(g, c, i);
        return;
    }
    loc[0] = (lbm_real *)(void *)base + c;
    for (i = 1; i < LBM__Q3; ++i) { /* off the faces: the neighbour without a wrap */
        size_t d = c + (size_t)((long)lbm_cx3d(i) + (long)nx * ((long)lbm_cy3d(i) + (long)ny * lbm_cz3d(i)));
        loc[i] = m[d] ? (lbm_real *)(void *)(base + (size_t)lbm_opposite3d(i) * stride) + d
                      : (lbm_real *)(void *)(base + (size_t)i * stride) + c;
    }
}

/* The range of the populations (store.lo, hi: STABILITY AND FAILED STEPS, as in 2D)
   widened to take n more values in; a NaN makes it unknown. */
LBM_FN void lbm__widen3d(lbm_grid3d *g, const lbm_real *f, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        double x = (double)f[i];
        if (!(x == x)) g->store.cert = 0;
        if (x < g->store.lo) g->store.lo = x;
        if (x > g->store.hi) g->store.hi = x;
    }
}

/* the range widened with cell c's 19 populations (after a write through lbm__at3d); a
   cell the layout takes as solid is not in the range */
LBM_FN void lbm__touch3d(lbm_grid3d *g, size_t c) {
    lbm_real f[LBM__Q3];
    if (!lbm__mask3d(g)[c]) return;
    lbm__pops3d(g, c, f);
    lbm__widen3d(g, f, LBM__Q3);
}

/* A fresh state: the natural layout, made for the present faces and cell types, the range
   unknown until the values come in. */
LBM_FN void lbm__fresh3d(lbm_grid3d *g) {
    size_t n = lbm_cells3d(g->nx, g->ny, g->nz), c;
    unsigned char *m = lbm__mask3d(g);
    int a;
    g->store.odd = 0;
    for (a = 0; a < 3; ++a) g->store.per[a] = g->face[2 * a].kind == LBM_FACE_PERIODIC;
    g->store.cert = 1;
    g->store.lo = HUGE_VAL;
    g->store.hi = -HUGE_VAL;
    for (c = 0; c < n; ++c) m[c] = (unsigned char)lbm__fluidlike3d(lbm__type3d(g, c));
}

/* Cell s's fluid-like byte set to `to`, and the populations whose place depends on it
   moved to where the layout now keeps them (the natural layout moves nothing): those of
   s and of its 18 neighbours, all read before any is written back (the places they leave
   are the places they take). */
LBM_FN void lbm__relayout3d(lbm_grid3d *g, size_t s, int to) {
    unsigned char *m = lbm__mask3d(g);
    lbm_real val[LBM__Q3 * LBM__Q3];
    size_t cell[LBM__Q3];
    int nc = 0, i, k;
    if (!g->store.odd) {
        m[s] = (unsigned char)to;
        return;
    }
    cell[nc++] = s;
    for (i = 1; i < LBM__Q3; ++i) {
        long d = lbm__beside3d(g, s, i, g->store.per);
        if (d >= 0) cell[nc++] = (size_t)d;
    }
    for (k = 0; k < nc; ++k)
        for (i = 0; i < LBM__Q3; ++i) val[LBM__Q3 * k + i] = *lbm__at3d(g, cell[k], i);
    m[s] = (unsigned char)to;
    for (k = 0; k < nc; ++k)
        for (i = 0; i < LBM__Q3; ++i) *lbm__at3d(g, cell[k], i) = val[LBM__Q3 * k + i];
}

/* The odd layout made for axis a periodic or not moved to `to`: the populations that
   cross the axis' faces trade places pairwise (f_i of a cell w on the low face with
   c_i . e_a = -1 and f_-i of the cell d = w + c_i across the wrap). */
LBM_FN void lbm__relayout_axis3d(lbm_grid3d *g, int a, int to) {
    if (g->store.odd && to != g->store.per[a]) {
        size_t n = lbm_cells3d(g->nx, g->ny, g->nz), c;
        const unsigned char *m = lbm__mask3d(g);
        int per1[3], i;
        per1[0] = g->store.per[0];
        per1[1] = g->store.per[1];
        per1[2] = g->store.per[2];
        per1[a] = 1;
        for (c = 0; c < n; ++c) {
            size_t r = c / (size_t)g->nx;
            size_t pos = a == 0 ? c % (size_t)g->nx : a == 1 ? r % (size_t)g->ny : r / (size_t)g->ny;
            if (pos != 0 || !m[c]) continue;
            for (i = 1; i < LBM__Q3; ++i) {
                long d;
                lbm_real *p, *q, t;
                if (lbm__c3d(a, i) != -1) continue;
                d = lbm__beside3d(g, c, i, per1);
                if (d < 0 || !m[d]) continue;
                p = lbm__pop3d(g, lbm_opposite3d(i)) + d;
                q = lbm__pop3d(g, i) + c;
                t = *p;
                *p = *q;
                *q = t;
            }
        }
    }
    g->store.per[a] = to;
}


/* ---- the collision ------------------------------------------------------------------------- */

typedef struct lbm__coll3d {
    lbm_real wp, wm, ap, am;      /* omega+, omega-, 1 - omega+/2, 1 - omega-/2 */
    lbm_real fx, fy, fz;          /* body force */
} lbm__coll3d;

LBM_FN lbm__coll3d lbm__coll3d_make(const lbm_grid3d *g) {
    lbm__coll3d k;
    double wp = 1.0 / (double)g->tau, wm = wp;
    if (g->collision == LBM_TRT) wm = 1.0 / ((double)g->magic / ((double)g->tau - 0.5) + 0.5);
    k.wp = (lbm_real)wp;
    k.wm = (lbm_real)wm;
    k.ap = (lbm_real)(1 - 0.5 * wp);
    k.am = (lbm_real)(1 - 0.5 * wm);
    k.fx = g->force[0];
    k.fy = g->force[1];
    k.fz = g->force[2];
    return k;
}

/* one pair (i, i + 1) of the TRT collision with Guo's force (the doc block's equations,
   split into even and odd parts); the rest population takes minus the sum of the others'
   changes, so that the collision conserves mass without the bias of rounded weights */
#define LBM__COLL3(i, CU, W)                                                                 \
    {                                                                                        \
        lbm_real cu_ = CU, cf_ = cfx_;                                                       \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);                 \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                                \
        lbm_real dp_ = k->ap * ((W) * (9 * cu_ * cf_ - 3 * uf_)) - k->wp * ((lbm_real)0.5 * (f[i] + f[i + 1]) - eqp_); \
        lbm_real dm_ = k->am * ((W) * 3 * cf_) - k->wm * ((lbm_real)0.5 * (f[i] - f[i + 1]) - eqm_); \
        f[i] += dp_ + dm_;                                                                   \
        f[i + 1] += dp_ - dm_;                                                               \
        dsum_ += dp_;                                                                        \
    }
/* c_i.F of pair i, the same expressions as c_i.u */
#define LBM__CF3_1 k->fx
#define LBM__CF3_3 k->fy
#define LBM__CF3_5 k->fz
#define LBM__CF3_7 (k->fx + k->fy)
#define LBM__CF3_9 (k->fx - k->fy)
#define LBM__CF3_11 (k->fx + k->fz)
#define LBM__CF3_13 (k->fx - k->fz)
#define LBM__CF3_15 (k->fy + k->fz)
#define LBM__CF3_17 (k->fy - k->fz)
#define LBM__COLL3_P(i, CU, W) LBM__COLL3_Q(i, CU, W, LBM__CF3_##i)
#define LBM__COLL3_Q(i, CU, W, CF)                                                           \
    {                                                                                        \
        const lbm_real cfx_ = CF;                                                            \
        LBM__COLL3(i, CU, W)                                                                 \
    }

/* f[0..18] (gathered, pre-collision; an array or a local the kernel keeps in registers)
   collided in place, k a pointer to the lbm__coll3d; sets rho_out and the velocity
   (j + F/2)/rho in ux_out, uy_out, uz_out (lvalues) */
#define LBM__COLLIDE3(k, f, rho_out, ux_out, uy_out, uz_out)                                \
    do {                                                                                     \
        lbm_real rho_, jx_, jy_, jz_, inv_, ux_, uy_, uz_, u15_, uf_, dsum_ = 0;             \
        rho_ = f[0] + f[1] + f[2] + f[3] + f[4] + f[5] + f[6] + f[7] + f[8] + f[9] + f[10] +  \
               f[11] + f[12] + f[13] + f[14] + f[15] + f[16] + f[17] + f[18];                \
        jx_ = (f[1] - f[2]) + (f[7] - f[8]) + (f[9] - f[10]) + (f[11] - f[12]) + (f[13] - f[14]); \
        jy_ = (f[3] - f[4]) + (f[7] - f[8]) - (f[9] - f[10]) + (f[15] - f[16]) + (f[17] - f[18]); \
        jz_ = (f[5] - f[6]) + (f[11] - f[12]) - (f[13] - f[14]) + (f[15] - f[16]) - (f[17] - f[18]); \
        inv_ = 1 / rho_;                                                                     \
        ux_ = (jx_ + (lbm_real)0.5 * k->fx) * inv_;                                          \
        uy_ = (jy_ + (lbm_real)0.5 * k->fy) * inv_;                                          \
        uz_ = (jz_ + (lbm_real)0.5 * k->fz) * inv_;                                          \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_ + uz_ * uz_);                          \
        uf_ = ux_ * k->fx + uy_ * k->fy + uz_ * k->fz;                                       \
        LBM__D3Q19_PAIRS(LBM__COLL3_P, ux_, uy_, uz_)                                        \
        f[0] -= 2 * dsum_;                                                                   \
        rho_out = rho_;                                                                      \
        ux_out = ux_;                                                                        \
        uy_out = uy_;                                                                        \
        uz_out = uz_;                                                                        \
    } while (0)

/* the same as a function: *rho_out the density, u[0..2] the velocity */
LBM_FN void lbm__collide3d(const lbm__coll3d *k, lbm_real *f, lbm_real *rho_out, lbm_real *u) {
    LBM__COLLIDE3(k, f, *rho_out, u[0], u[1], u[2]);
}

/* ---- the 3D state: init, populations ------------------------------------------------------- */

LBM_FN int lbm__init_status3d(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz, lbm_real *feq) {
    double r = 0;
    int i;
    if (!lbm__finite_r(rho) || !lbm__finite_r(ux) || !lbm__finite_r(uy) || !lbm__finite_r(uz))
        return LBM_ERR_NON_FINITE;
    if (!(rho > 0)) return LBM_ERR_INVALID_ARGUMENT;
    lbm_equilibrium3d(rho, ux, uy, uz, feq);
    for (i = 0; i < LBM__Q3; ++i) r += (double)feq[i];
    if (!lbm__finite(r)) return LBM_ERR_NON_FINITE;
    return r > 0 ? LBM_OK : LBM_ERR_INVALID_ARGUMENT;
}

/* f = f^eq(rho, u) in every cell (solid ones too, so that a cell a host turns fluid
   starts at rest density), in the natural layout. rho > 0 and finite, else
   LBM_ERR_INVALID_ARGUMENT / LBM_ERR_NON_FINITE with nothing written. */
LBM_FN int lbm_init_uniform3d(lbm_grid3d *g, lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz) {
    lbm_real feq[LBM__Q3];
    size_t n, c;
    int st = lbm__check_views3d(g), i;
    if (st) return st;
    st = lbm__init_status3d(rho, ux, uy, uz, feq);
    if (st) return st;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    lbm__fresh3d(g);
    for (i = 0; i < LBM__Q3; ++i) {
        lbm_real *p = lbm__pop3d(g, i);
        for (c = 0; c < n; ++c) p[c] = feq[i];
    }
    lbm__widen3d(g, feq, LBM__Q3);
    return LBM_OK;
}

/* The same with rho, ux, uy, uz per cell (the velocities may be NULL: 0), every cell's
   values checked before anything is written. */
LBM_FN int lbm_init_equilibrium3d(lbm_grid3d *g, const lbm_real *rho, const lbm_real *ux, const lbm_real *uy,
                                  const lbm_real *uz) {
    lbm_real feq[LBM__Q3];
    size_t n, c;
    int st = lbm__check_views3d(g), i;
    if (st) return st;
    if (!rho) return LBM_ERR_INVALID_ARGUMENT;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        st = lbm__init_status3d(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, uz ? uz[c] : 0, feq);
        if (st) return st;
    }
    lbm__fresh3d(g);
    for (c = 0; c < n; ++c) {
        lbm_equilibrium3d(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, uz ? uz[c] : 0, feq);
        for (i = 0; i < LBM__Q3; ++i) lbm__pop3d(g, i)[c] = feq[i];
        if (lbm__mask3d(g)[c]) lbm__widen3d(g, feq, LBM__Q3);
    }
    return LBM_OK;
}

/* The 19 post-collision populations of cell c into f (lbm_populations3d) or from f
   (lbm_set_populations3d, taken as they are: lbm_check3d finds a bad value, the next step
   refuses it), natural order, wherever the layout keeps them. LBM_ERR_INVALID_ARGUMENT
   for a cell out of range or a NULL f. */
LBM_FN int lbm_populations3d(const lbm_grid3d *g, long c, lbm_real *f) {
    int st = lbm__check_views3d(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= lbm_cells3d(g->nx, g->ny, g->nz)) return LBM_ERR_INVALID_ARGUMENT;
    lbm__pops3d(g, (size_t)c, f);
    return LBM_OK;
}
LBM_FN int lbm_set_populations3d(lbm_grid3d *g, long c, const lbm_real *f) {
    int i, st = lbm__check_views3d(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= lbm_cells3d(g->nx, g->ny, g->nz)) return LBM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < LBM__Q3; ++i) *lbm__at3d(g, (size_t)c, i) = f[i];
    if (lbm__mask3d(g)[c]) lbm__widen3d(g, f, LBM__Q3);
    return LBM_OK;
}

/* ---- checks -------------------------------------------------------------------------------- */

/* parameters, faces and spheres: what the step checks before it sweeps */
LBM_FN int lbm__check_params3d(const lbm_grid3d *g) {
    int a, k;
    if (!lbm__finite_r(g->tau) || !(g->tau > (lbm_real)0.5)) return LBM_ERR_BAD_TAU;
    if (g->collision != LBM_BGK && g->collision != LBM_TRT) return LBM_ERR_INVALID_ARGUMENT;
    if (g->psm_weight != LBM_PSM_B_TAU && g->psm_weight != LBM_PSM_B_EPS) return LBM_ERR_INVALID_ARGUMENT;
    if (g->collision == LBM_TRT && (!lbm__finite_r(g->magic) || !(g->magic > 0))) return LBM_ERR_BAD_TAU;
    for (a = 0; a < 3; ++a) {
        if (!lbm__finite_r(g->force[a])) return LBM_ERR_NON_FINITE;
        /* a lattice force of 1 or more changes the velocity by the lattice speed in one step:
           no stable state, and its rounding in the collision can break the mass budget */
        if (!(fabs((double)g->force[a]) < 1)) return LBM_ERR_INVALID_ARGUMENT;
    }
    if (!lbm__finite_r(g->rho_wall)) return LBM_ERR_NON_FINITE;
    if (!(g->rho_wall > 0)) return LBM_ERR_INVALID_ARGUMENT;
    for (k = 0; k < 6; ++k) {
        const lbm_face3d *f = &g->face[k];
        if (f->kind != LBM_FACE_PERIODIC && f->kind != LBM_FACE_WALL && f->kind != LBM_FACE_OUTFLOW) return LBM_ERR_BAD_EDGE;
        if (f->kind == LBM_FACE_OUTFLOW && (k < 2 ? g->nx : k < 4 ? g->ny : g->nz) < 2) return LBM_ERR_BAD_EDGE;
        if ((f->kind == LBM_FACE_PERIODIC) != (g->face[k ^ 1].kind == LBM_FACE_PERIODIC)) return LBM_ERR_BAD_EDGE;
        for (a = 0; a < 3; ++a)
            if (!lbm__finite_r(f->u[a])) return LBM_ERR_BAD_EDGE;
    }
    if (g->spheres) {
        const lbm_spheres3d *s = g->spheres;
        int q;
        if (!g->psm_frac || !g->psm_owner || s->n < 0) return LBM_ERR_INVALID_ARGUMENT;
        if (s->n > 0 && (!s->x || !s->y || !s->z || !s->fx || !s->fy || !s->fz || !s->tx || !s->ty || !s->tz))
            return LBM_ERR_INVALID_ARGUMENT;
        for (q = 0; q < s->n; ++q) {
            double v = (double)s->x[q] + (double)s->y[q] + (double)s->z[q];
            if (s->vx) v += (double)s->vx[q];
            if (s->vy) v += (double)s->vy[q];
            if (s->vz) v += (double)s->vz[q];
            if (s->wx) v += (double)s->wx[q];
            if (s->wy) v += (double)s->wy[q];
            if (s->wz) v += (double)s->wz[q];
            if (!lbm__finite(v)) return LBM_ERR_NON_FINITE;
        }
    }
    return LBM_OK;
}

/* cell c's type and what it needs (partial cells: a sphere and a fraction in [0, 1]) */
LBM_FN int lbm__check_type3d(const lbm_grid3d *g, size_t c) {
    int t = lbm__type3d(g, c);
    if (t == LBM_FLUID || t == LBM_SOLID) return LBM_OK;
    if (t != LBM_PARTIAL) return LBM_ERR_BAD_CELL_TYPE;
    if (!g->spheres || !g->psm_frac || !g->psm_owner) return LBM_ERR_BAD_CELL_TYPE;
    if (g->psm_owner[c] < 0 || g->psm_owner[c] >= g->spheres->n) return LBM_ERR_BAD_CELL_TYPE;
    if (!((double)g->psm_frac[c] >= 0 && (double)g->psm_frac[c] <= 1)) return LBM_ERR_BAD_CELL_TYPE;
    return LBM_OK;
}

/* Full validation, one pass over the grid: the work block, parameters, faces, spheres,
   every cell's type (LBM_FLUID, LBM_SOLID, LBM_PARTIAL with its sphere and fraction) and
   the finite populations of the fluid-like cells. *where (may be NULL): the offending
   cell, -1 when the fault is not at a cell. */
LBM_FN int lbm_check3d(const lbm_grid3d *g, long *where) {
    size_t n, c;
    int st, i;
    if (where) *where = -1;
    st = lbm__check_views3d(g);
    if (st) return st;
    st = lbm__check_params3d(g);
    if (st) return st;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        st = lbm__check_type3d(g, c);
        if (!st && lbm__fluidlike3d(lbm__type3d(g, c)))
            for (i = 0; i < LBM__Q3; ++i)
                if (!lbm__finite_r(*lbm__at3d(g, c, i))) st = LBM_ERR_NON_FINITE;
        if (st) {
            if (where) *where = (long)c;
            return st;
        }
    }
    return LBM_OK;
}

/* ---- the step ------------------------------------------------------------------------------ */

#define LBM__LANES3 8 /* cells per call of the fixed-length fast kernel */

/* what the pre-pass found in a row of x (a byte per row in the work block) */
enum { LBM__ROW3_PLAIN = 1, LBM__ROW3_SOLID = 2, LBM__ROW3_PARTIAL = 4, LBM__ROW3_CHANGE = 8 };

/* A sweep over the cells: the grid, the collision, the population arrays, the open
   faces' gathered values, the row flags; commit: write the new populations (else a
   trial: compute, write nothing, flag). */
typedef struct lbm__sweep3d {
    const lbm_grid3d *g;
    lbm__coll3d k;
    lbm_real *p[LBM__Q3];
    const lbm_real *oq;
    const unsigned char *rows;
    long off[LBM__Q3];            /* c_i as a cell offset, cx + nx (cy + ny cz) */
    int per[3], odd, commit;
    double tm;                    /* tau - 1/2 */
} lbm__sweep3d;

/* what one thread's part of a sweep collects: a trial the smallest density and a NaN
   flag per lane of the fast kernel and the first failing cell's status; a commit the
   range of the populations it wrote, per lane */
typedef struct lbm__acc3d {
    lbm_real lo[LBM__LANES3], nf[LBM__LANES3], vlo[LBM__LANES3], vhi[LBM__LANES3];
    int bad;
} lbm__acc3d;

LBM_FN void lbm__acc_init3d(lbm__acc3d *a) {
    int j;
    for (j = 0; j < LBM__LANES3; ++j) {
        a->lo[j] = 1;
        a->nf[j] = 0;
        a->vlo[j] = (lbm_real)HUGE_VAL;
        a->vhi[j] = -(lbm_real)HUGE_VAL;
    }
    a->bad = LBM_OK;
}

/* the place of the value an open face's cell (x, y, z) pulls in direction i (one of the
   five that come in through face f) among the faces' gathered values */
LBM_FN size_t lbm__face_slot3d(const lbm_grid3d *g, int f, int x, int y, int z, int i) {
    size_t nx = (size_t)g->nx, ny = (size_t)g->ny, nz = (size_t)g->nz, area[3], o = 0, p;
    int a = f / 2, sg = f & 1 ? -1 : 1, k = 0, j;
    area[0] = ny * nz;
    area[1] = nx * nz;
    area[2] = nx * ny;
    for (j = 0; j < f; ++j) o += 5 * area[j / 2];
    for (j = 1; j < i; ++j) k += lbm__c3d(a, j) == sg;
    p = a == 0 ? (size_t)y + ny * (size_t)z : a == 1 ? (size_t)x + nx * (size_t)z : (size_t)x + nx * (size_t)y;
    return o + 5 * p + (size_t)k;
}

/* Before a step, for every fluid-like cell of an open (LBM_FACE_OUTFLOW) face and each
   direction coming in through that face alone: f_i*(x - n - c_i), the value its pull
   takes (lbm__gather3d), which the step overwrites in place before the cell is reached. */
LBM_FN void lbm__gather_faces3d(const lbm_grid3d *g, const int *per, lbm_real *q) {
    int f, n[3];
    n[0] = g->nx;
    n[1] = g->ny;
    n[2] = g->nz;
    for (f = 0; f < 6; ++f) {
        int a = f / 2, sg = f & 1 ? -1 : 1, b = a == 0 ? 1 : 0, e = a == 2 ? 1 : 2, u, v, i;
        if (g->face[f].kind != LBM_FACE_OUTFLOW) continue;
        for (v = 0; v < n[e]; ++v)
            for (u = 0; u < n[b]; ++u) {
                int x[3];
                size_t c;
                x[a] = f & 1 ? n[a] - 1 : 0;
                x[b] = u;
                x[e] = v;
                c = (size_t)x[0] + (size_t)n[0] * ((size_t)x[1] + (size_t)n[1] * (size_t)x[2]);
                if (!lbm__fluidlike3d(lbm__type3d(g, c))) continue;
                for (i = 1; i < LBM__Q3; ++i) {
                    int s[3], d, in = 1;
                    size_t sc;
                    if (lbm__c3d(a, i) != sg) continue;
                    for (d = 0; d < 3; ++d) {
                        s[d] = x[d] - lbm__c3d(d, i);
                        if (d == a || (s[d] >= 0 && s[d] < n[d])) continue;
                        if (!per[d]) in = 0;
                        s[d] += s[d] < 0 ? n[d] : -n[d];
                    }
                    if (!in) continue; /* beyond a second face: bounced back */
                    s[a] = x[a];
                    sc = (size_t)s[0] + (size_t)n[0] * ((size_t)s[1] + (size_t)n[1] * (size_t)s[2]);
                    if (lbm__fluidlike3d(lbm__type3d(g, sc)))
                        q[lbm__face_slot3d(g, f, x[0], x[1], x[2], i)] = *lbm__at3d(g, sc, i);
                }
            }
    }
}

/* Pull of cell (x, y, z): f_i from x - c_i, or bounced back from the cell's own -i where
   x - c_i is not fluid-like or lies beyond a wall face (plus the moving wall's
   6 w_i rho_w c_i.u_w), or, beyond an outflow face, the f_i that the neighbour x - n (n
   the face's outer normal) pulls, f_i*(x - n - c_i) (bounced back where that cell is not
   fluid-like or lies beyond another face). loc[i]: where f_i was read, where the new
   f_-i goes (THE 3D GAS: array i at x - c_i in the even step where that cell is
   fluid-like, else array -i at x). acc (may be NULL): acc[0..2] gain the momentum each
   bounce gives the wall, acc[3 + face] the mass each outflow face lets out (what leaves,
   f_-i*(x), minus what comes in, f_i). */
LBM_FN void lbm__gather3d(const lbm__sweep3d *w, int x, int y, int z, lbm_real **loc, lbm_real *f, double *acc) {
    const lbm_grid3d *g = w->g;
    size_t c = (size_t)x + (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int i;
    loc[0] = w->p[0] + c;
    f[0] = *loc[0];
    if (x > 0 && x < g->nx - 1 && y > 0 && y < g->ny - 1 && z > 0 && z < g->nz - 1) {
        /* no face in reach: the sources at plain offsets; in the odd step every
           population, streamed or bounced back, is in the cell's own places */
        if (w->odd && !acc) {
            for (i = 1; i < LBM__Q3; ++i) {
                loc[i] = w->p[lbm_opposite3d(i)] + c;
                f[i] = *loc[i];
            }
            return;
        }
        for (i = 1; i < LBM__Q3; ++i) {
            size_t sc = c - (size_t)w->off[i];
            loc[i] = w->p[lbm_opposite3d(i)] + c;
            if (lbm__fluidlike3d(lbm__type3d(g, sc))) {
                if (!w->odd) loc[i] = w->p[i] + sc;
                f[i] = *loc[i];
                continue;
            }
            f[i] = *loc[i];
            if (acc) {
                double m = (double)f[i] + (double)f[i];
                acc[0] -= lbm_cx3d(i) * m;
                acc[1] -= lbm_cy3d(i) * m;
                acc[2] -= lbm_cz3d(i) * m;
            }
        }
        return;
    }
    for (i = 1; i < LBM__Q3; ++i) {
        int cx = lbm_cx3d(i), cy = lbm_cy3d(i), cz = lbm_cz3d(i), s[3], n[3], a, face = -1, out = 0, kind;
        lbm_real *own = w->p[lbm_opposite3d(i)] + c, back;
        s[0] = x - cx;
        s[1] = y - cy;
        s[2] = z - cz;
        n[0] = g->nx;
        n[1] = g->ny;
        n[2] = g->nz;
        for (a = 0; a < 3; ++a) {
            if (s[a] >= 0 && s[a] < n[a]) continue;
            if (w->per[a]) s[a] += s[a] < 0 ? n[a] : -n[a];
            else if (face < 0) face = 2 * a + (s[a] >= n[a]);
            else out = 1; /* beyond a second face */
        }
        kind = face < 0 ? LBM_FACE_PERIODIC : g->face[face].kind;
        loc[i] = own;
        if (kind == LBM_FACE_OUTFLOW && !out) {
            size_t sc;
            s[face / 2] = face / 2 == 0 ? x : face / 2 == 1 ? y : z; /* x - n - c_i */
            sc = (size_t)s[0] + (size_t)g->nx * ((size_t)s[1] + (size_t)g->ny * (size_t)s[2]);
            back = *own;
            f[i] = lbm__fluidlike3d(lbm__type3d(g, sc)) ? w->oq[lbm__face_slot3d(g, face, x, y, z, i)] : back;
            if (acc) acc[3 + face] += (double)back - (double)f[i];
            continue;
        }
        if (face < 0) {
            size_t sc = (size_t)s[0] + (size_t)g->nx * ((size_t)s[1] + (size_t)g->ny * (size_t)s[2]);
            if (lbm__fluidlike3d(lbm__type3d(g, sc))) {
                if (!w->odd) loc[i] = w->p[i] + sc;
                f[i] = *loc[i];
                continue;
            }
        }
        back = *own;
        if (face < 0 || kind == LBM_FACE_OUTFLOW) {
            f[i] = back; /* a solid cell, or beyond two faces, one of them open: bounced back */
        } else {
            const lbm_real *u = g->face[face].u;
            f[i] = back + 6 * lbm_weight3d(i) * g->rho_wall * ((lbm_real)cx * u[0] + (lbm_real)cy * u[1] + (lbm_real)cz * u[2]);
        }
        if (acc) {
            double m = (double)back + (double)f[i];
            acc[0] -= cx * m;
            acc[1] -= cy * m;
            acc[2] -= cz * m;
        }
    }
}

/* the surface velocity u_s of sphere q at the centre of cell (x, y, z) and the arm r */
LBM_FN void lbm__sphere_u3d(const lbm_grid3d *g, int q, int x, int y, int z, double *r, double *us) {
    const lbm_spheres3d *s = g->spheres;
    double w[3];
    r[0] = x - (double)s->x[q];
    r[1] = y - (double)s->y[q];
    r[2] = z - (double)s->z[q];
    if (g->face[0].kind == LBM_FACE_PERIODIC) r[0] = lbm__nearest(r[0], g->nx);
    if (g->face[2].kind == LBM_FACE_PERIODIC) r[1] = lbm__nearest(r[1], g->ny);
    if (g->face[4].kind == LBM_FACE_PERIODIC) r[2] = lbm__nearest(r[2], g->nz);
    w[0] = s->wx ? (double)s->wx[q] : 0;
    w[1] = s->wy ? (double)s->wy[q] : 0;
    w[2] = s->wz ? (double)s->wz[q] : 0;
    us[0] = (s->vx ? (double)s->vx[q] : 0) + w[1] * r[2] - w[2] * r[1];
    us[1] = (s->vy ? (double)s->vy[q] : 0) + w[2] * r[0] - w[0] * r[2];
    us[2] = (s->vz ? (double)s->vz[q] : 0) + w[0] * r[1] - w[1] * r[0];
}

/* The partially saturated collision of cell c = (x, y, z), f gathered: f_i <- f_i +
   (1 - B) (collision) + B Omega_i^s; when F is not NULL, the force the cell puts on its
   sphere, -B sum_i Omega_i^s c_i, and its arm. */
LBM_FN void lbm__psm3d(const lbm__sweep3d *w, int x, int y, int z, size_t c, lbm_real *f, lbm_real *rho,
                       double *F, double *arm) {
    const lbm_grid3d *g = w->g;
    lbm_real fc[LBM__Q3], feq[LBM__Q3], feqs[LBM__Q3], u[3];
    double eps = (double)g->psm_frac[c], B, us[3], r[3], fx = 0, fy = 0, fz = 0;
    int i, q = g->psm_owner[c];
    B = g->psm_weight == LBM_PSM_B_EPS ? eps : eps * w->tm / ((1 - eps) + w->tm);
    for (i = 0; i < LBM__Q3; ++i) fc[i] = f[i];
    lbm__collide3d(&w->k, fc, rho, u);
    lbm__sphere_u3d(g, q, x, y, z, r, us);
    lbm_equilibrium3d(*rho, u[0], u[1], u[2], feq);
    lbm_equilibrium3d(*rho, (lbm_real)us[0], (lbm_real)us[1], (lbm_real)us[2], feqs);
    for (i = 0; i < LBM__Q3; ++i) {
        int o = lbm_opposite3d(i);
        double bo = B * ((double)f[o] - (double)feq[o] + (double)feqs[i] - (double)f[i]);
        fx -= bo * lbm_cx3d(i);
        fy -= bo * lbm_cy3d(i);
        fz -= bo * lbm_cz3d(i);
        fc[i] = (lbm_real)((double)f[i] + (1 - B) * ((double)fc[i] - (double)f[i]) + bo);
    }
    for (i = 0; i < LBM__Q3; ++i) f[i] = fc[i];
    if (F) {
        F[0] = fx;
        F[1] = fy;
        F[2] = fz;
        arm[0] = r[0];
        arm[1] = r[1];
        arm[2] = r[2];
    }
}

/* One cell by the general path: gathered, collided; a trial tests the new populations
   (the first failing cell's status in a->bad), a commit writes each new f_-i where f_i
   was read and widens the range. Solid cells keep theirs. */
LBM_FN void lbm__cell3d(const lbm__sweep3d *w, int x, int y, int z, lbm__acc3d *a) {
    const lbm_grid3d *g = w->g;
    size_t c = (size_t)x + (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int t = lbm__type3d(g, c), i;
    lbm_real *loc[LBM__Q3], f[LBM__Q3], rho, u[3], sum = 0;
    if (!lbm__fluidlike3d(t)) return;
    lbm__gather3d(w, x, y, z, loc, f, NULL);
    if (t == LBM_PARTIAL) lbm__psm3d(w, x, y, z, c, f, &rho, NULL, NULL);
    else lbm__collide3d(&w->k, f, &rho, u);
    if (w->commit) {
        for (i = 0; i < LBM__Q3; ++i) {
            lbm_real v = f[lbm_opposite3d(i)];
            *loc[i] = v;
            if (v < a->vlo[0]) a->vlo[0] = v;
            if (v > a->vhi[0]) a->vhi[0] = v;
        }
        return;
    }
    for (i = 0; i < LBM__Q3; ++i) sum += f[i];
    if (a->bad) return;
    if (!(rho > 0)) a->bad = LBM_ERR_UNSTABLE;
    else if (!lbm__finite_r(sum)) a->bad = LBM_ERR_NON_FINITE;
}

/* The fast kernel: N cells of plain fluid, one pointer per direction i at the place
   where cell j's f_i is read and its new f_-i written (array i shifted by -c_i in the
   even step, array -i unshifted in the odd one, array -i behind a wall at rest: THE 3D
   GAS), restrict, so that the loop over the cells vectorises. A commit writes and keeps
   the smallest and largest value written per lane (vlo, vhi); a trial writes nothing
   and keeps per lane the smallest density (lo) and 0 or NaN (nf: f_0 - f_0 of the new
   rest population, which carries every other change). */
#define LBM__P19(Q) Q lbm_real *LBM__RESTRICT p0, Q lbm_real *LBM__RESTRICT p1, Q lbm_real *LBM__RESTRICT p2, \
    Q lbm_real *LBM__RESTRICT p3, Q lbm_real *LBM__RESTRICT p4, Q lbm_real *LBM__RESTRICT p5,                \
    Q lbm_real *LBM__RESTRICT p6, Q lbm_real *LBM__RESTRICT p7, Q lbm_real *LBM__RESTRICT p8,                \
    Q lbm_real *LBM__RESTRICT p9, Q lbm_real *LBM__RESTRICT p10, Q lbm_real *LBM__RESTRICT p11,              \
    Q lbm_real *LBM__RESTRICT p12, Q lbm_real *LBM__RESTRICT p13, Q lbm_real *LBM__RESTRICT p14,            \
    Q lbm_real *LBM__RESTRICT p15, Q lbm_real *LBM__RESTRICT p16, Q lbm_real *LBM__RESTRICT p17,            \
    Q lbm_real *LBM__RESTRICT p18
#define LBM__R19(S) S(0) S(1) S(2) S(3) S(4) S(5) S(6) S(7) S(8) S(9) S(10) S(11) S(12) S(13) S(14) S(15) S(16) S(17) S(18)
#define LBM__LD3(i) f[i] = p##i[j];
#define LBM__MIN4(a, b, c, d) LBM__MIN(LBM__MIN(a, b), LBM__MIN(c, d))
#define LBM__MAX4(a, b, c, d) LBM__MAX(LBM__MAX(a, b), LBM__MAX(c, d))
#define LBM__AA3_BODY(N)                                                                     \
    int j;                                                                                   \
    for (j = 0; j < (N); ++j) {                                                              \
        lbm_real f[LBM__Q3], rho, ux, uy, uz, l_, h_;                                        \
        LBM__R19(LBM__LD3)                                                                   \
        LBM__COLLIDE3(k, f, rho, ux, uy, uz);                                                \
        (void)rho;                                                                           \
        (void)ux;                                                                            \
        (void)uy;                                                                            \
        (void)uz;                                                                            \
        p0[j] = f[0]; p1[j] = f[2]; p2[j] = f[1]; p3[j] = f[4]; p4[j] = f[3];                \
        p5[j] = f[6]; p6[j] = f[5]; p7[j] = f[8]; p8[j] = f[7]; p9[j] = f[10];               \
        p10[j] = f[9]; p11[j] = f[12]; p12[j] = f[11]; p13[j] = f[14]; p14[j] = f[13];       \
        p15[j] = f[16]; p16[j] = f[15]; p17[j] = f[18]; p18[j] = f[17];                      \
        l_ = LBM__MIN(LBM__MIN(LBM__MIN4(f[0], f[1], f[2], f[3]), LBM__MIN4(f[4], f[5], f[6], f[7])), \
                      LBM__MIN(LBM__MIN4(f[8], f[9], f[10], f[11]), LBM__MIN4(f[12], f[13], f[14], f[15]))); \
        h_ = LBM__MAX(LBM__MAX(LBM__MAX4(f[0], f[1], f[2], f[3]), LBM__MAX4(f[4], f[5], f[6], f[7])), \
                      LBM__MAX(LBM__MAX4(f[8], f[9], f[10], f[11]), LBM__MAX4(f[12], f[13], f[14], f[15]))); \
        l_ = LBM__MIN(l_, LBM__MIN(LBM__MIN(f[16], f[17]), f[18]));                        \
        h_ = LBM__MAX(h_, LBM__MAX(LBM__MAX(f[16], f[17]), f[18]));                        \
        vlo[j] = LBM__MIN(vlo[j], l_);                                                       \
        vhi[j] = LBM__MAX(vhi[j], h_);                                                       \
    }
#define LBM__TRIAL3_BODY(N)                                                                  \
    int j;                                                                                   \
    for (j = 0; j < (N); ++j) {                                                              \
        lbm_real f[LBM__Q3], rho, ux, uy, uz;                                                \
        LBM__R19(LBM__LD3)                                                                   \
        LBM__COLLIDE3(k, f, rho, ux, uy, uz);                                                \
        (void)ux;                                                                            \
        (void)uy;                                                                            \
        (void)uz;                                                                            \
        lo[j] = rho < lo[j] ? rho : lo[j];                                                   \
        nf[j] += f[0] - f[0];                                                                \
    }
LBM_FN void lbm__aa3d_block(const lbm__coll3d *LBM__RESTRICT k, LBM__P19(), lbm_real *LBM__RESTRICT vlo,
                            lbm_real *LBM__RESTRICT vhi) {
    LBM__AA3_BODY(LBM__LANES3)
}
LBM_FN void lbm__aa3d_n(const lbm__coll3d *LBM__RESTRICT k, LBM__P19(), lbm_real *LBM__RESTRICT vlo,
                        lbm_real *LBM__RESTRICT vhi, int n) {
    LBM__AA3_BODY(n)
}
LBM_FN void lbm__trial3d_block(const lbm__coll3d *LBM__RESTRICT k, LBM__P19(const), lbm_real *LBM__RESTRICT lo,
                               lbm_real *LBM__RESTRICT nf) {
    LBM__TRIAL3_BODY(LBM__LANES3)
}
LBM_FN void lbm__trial3d_n(const lbm__coll3d *LBM__RESTRICT k, LBM__P19(const), lbm_real *LBM__RESTRICT lo,
                           lbm_real *LBM__RESTRICT nf, int n) {
    LBM__TRIAL3_BODY(n)
}

/* the directions of row (y, z) whose source row lies beyond a wall face (bounced back),
   and where each direction's cell x is read: p[i] + (base[i] + x) */
LBM_FN int lbm__row_places3d(const lbm__sweep3d *w, int y, int z, int *bb, lbm_real **p, size_t *base) {
    const lbm_grid3d *g = w->g;
    size_t rb = (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int i, any = 0;
    for (i = 0; i < LBM__Q3; ++i) {
        int sy = y - lbm_cy3d(i), sz = z - lbm_cz3d(i);
        bb[i] = ((sy < 0 || sy >= g->ny) && !w->per[1]) || ((sz < 0 || sz >= g->nz) && !w->per[2]);
        any |= bb[i];
        sy = sy < 0 ? sy + g->ny : sy >= g->ny ? sy - g->ny : sy;
        sz = sz < 0 ? sz + g->nz : sz >= g->nz ? sz - g->nz : sz;
        if (w->odd || bb[i]) { /* the cell's own array -i */
            p[i] = w->p[lbm_opposite3d(i)];
            base[i] = rb;
        } else {
            p[i] = w->p[i];
            base[i] = (size_t)g->nx * ((size_t)sy + (size_t)g->ny * (size_t)sz) - (size_t)(long)lbm_cx3d(i);
        }
    }
    return any;
}

/* the cells [xa, xb) of a row through the fast kernel, direction i of cell x read and
   written at p[i] + (base[i] + x) */
LBM_FN void lbm__span3d(const lbm__sweep3d *w, lbm_real *const *p, const size_t *base, int xa, int xb, lbm__acc3d *a) {
    int x;
#define LBM__PA3(i) p[i] + (base[i] + (size_t)x),
    for (x = xa; x + LBM__LANES3 <= xb; x += LBM__LANES3) {
        if (w->commit) lbm__aa3d_block(&w->k, LBM__R19(LBM__PA3) a->vlo, a->vhi);
        else lbm__trial3d_block(&w->k, LBM__R19(LBM__PA3) a->lo, a->nf);
    }
    if (x < xb) {
        if (w->commit) lbm__aa3d_n(&w->k, LBM__R19(LBM__PA3) a->vlo, a->vhi, xb - x);
        else lbm__trial3d_n(&w->k, LBM__R19(LBM__PA3) a->lo, a->nf, xb - x);
    }
#undef LBM__PA3
}

/* the cells [xa, xb) of row (y, z) through the fast kernel, and its two end cells when x
   is periodic (the odd step reads only a cell's own places: the whole row at once) */
LBM_FN void lbm__run3d(const lbm__sweep3d *w, int y, int z, int xa, int xb, lbm__acc3d *a) {
    const lbm_grid3d *g = w->g;
    lbm_real *p[LBM__Q3];
    size_t base[LBM__Q3];
    int i, x, bb[LBM__Q3];
    lbm__row_places3d(w, y, z, bb, p, base);
    if (w->odd && w->per[0]) {
        xa = 0;
        xb = g->nx;
    }
    lbm__span3d(w, p, base, xa, xb, a);
    if (w->per[0] && !w->odd) { /* the two end cells of a periodic row, sources wrapped */
        lbm_real *sp[LBM__Q3];
        size_t rb = (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
        int e;
        for (e = 0; e < 2; ++e) {
            x = e ? g->nx - 1 : 0;
            for (i = 0; i < LBM__Q3; ++i) {
                int sx = x - lbm_cx3d(i);
                sx = sx < 0 ? sx + g->nx : sx >= g->nx ? sx - g->nx : sx;
                sp[i] = bb[i] ? p[i] + (rb + (size_t)x) : p[i] + (base[i] + (size_t)(long)lbm_cx3d(i) + (size_t)sx);
            }
#define LBM__SP3(i) sp[i],
            if (w->commit) lbm__aa3d_n(&w->k, LBM__R19(LBM__SP3) a->vlo, a->vhi, 1);
            else lbm__trial3d_n(&w->k, LBM__R19(LBM__SP3) a->lo, a->nf, 1);
#undef LBM__SP3
        }
    }
}

/* Row flags (LBM__ROW3_*) and the types checked on the way (LBM_ERR_BAD_CELL_TYPE,
   *where the cell); CHANGE where a cell's fluid-like byte of the layout differs from its
   type */
LBM_FN int lbm__scan3d(const lbm_grid3d *g, unsigned char *rows, long *where) {
    size_t nr = (size_t)g->ny * (size_t)g->nz, r, x, nx = (size_t)g->nx;
    const unsigned char *mask = lbm__mask3d(g);
    for (r = 0; r < nr; ++r) {
        const unsigned char *m = mask + r * nx;
        unsigned char fl = LBM__ROW3_PLAIN;
        unsigned any = 0, ch = 0;
        if (g->type) {
            const unsigned char *t = g->type + r * nx;
            for (x = 0; x < nx; ++x) any |= t[x];
            if (any) {
                fl = 0;
                for (x = 0; x < nx; ++x) {
                    int st;
                    ch |= (unsigned)(m[x] != (unsigned char)lbm__fluidlike3d(t[x]));
                    if (t[x] == LBM_FLUID) continue;
                    st = lbm__check_type3d(g, r * nx + x);
                    if (st) {
                        *where = (long)(r * nx + x);
                        return st;
                    }
                    fl |= t[x] == LBM_SOLID ? LBM__ROW3_SOLID : LBM__ROW3_PARTIAL;
                }
            }
        }
        if (!any)
            for (x = 0; x < nx; ++x) ch |= (unsigned)(m[x] ^ 1u);
        rows[r] = (unsigned char)(fl | (ch ? LBM__ROW3_CHANGE : 0));
    }
    return LBM_OK;
}

/* Before a step: the layout brought up to the present cell types and faces (no value
   changes; a cell that turned fluid-like widens the range with its populations) */
LBM_FN void lbm__prescan3d(lbm_grid3d *g, const unsigned char *rows) {
    size_t nr = (size_t)g->ny * (size_t)g->nz, r, x, nx = (size_t)g->nx;
    unsigned char *m = lbm__mask3d(g);
    int a;
    for (r = 0; r < nr; ++r) {
        if (!(rows[r] & LBM__ROW3_CHANGE)) continue;
        for (x = 0; x < nx; ++x) {
            size_t c = r * nx + x;
            int fl = lbm__fluidlike3d(lbm__type3d(g, c));
            if (fl == m[c]) continue;
            lbm__relayout3d(g, c, fl);
            if (fl) lbm__touch3d(g, c);
        }
    }
    for (a = 0; a < 3; ++a) lbm__relayout_axis3d(g, a, g->face[2 * a].kind == LBM_FACE_PERIODIC);
}

/* face k a wall at rest (the fast kernel bounces back from it by pointer alone) */
LBM_FN int lbm__rest_wall3d(const lbm_grid3d *g, int k) {
    const lbm_face3d *f = &g->face[k];
    return f->kind == LBM_FACE_WALL && f->u[0] == 0 && f->u[1] == 0 && f->u[2] == 0;
}

/* face k a wall that moves */
LBM_FN int lbm__moving_wall3d(const lbm_grid3d *g, int k) {
    return g->face[k].kind == LBM_FACE_WALL && !lbm__rest_wall3d(g, k);
}

/* row (y, z) and its eight neighbour rows all plain, each inside the grid or beyond a
   wall face at rest */
LBM_FN int lbm__fast_row3d(const lbm__sweep3d *w, int y, int z) {
    const lbm_grid3d *g = w->g;
    int dy, dz;
    if (g->nx < 3) return 0;
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy) {
            int sy = y + dy, sz = z + dz, out = 0;
            if (sy < 0 || sy >= g->ny) {
                if (!w->per[1] && !lbm__rest_wall3d(g, sy < 0 ? 2 : 3)) return 0;
                out |= !w->per[1];
                sy = sy < 0 ? sy + g->ny : sy - g->ny;
            }
            if (sz < 0 || sz >= g->nz) {
                if (!w->per[2] && !lbm__rest_wall3d(g, sz < 0 ? 4 : 5)) return 0;
                out |= !w->per[2];
                sz = sz < 0 ? sz + g->nz : sz - g->nz;
            }
            if (!out && !(w->rows[(size_t)sy + (size_t)g->ny * (size_t)sz] & LBM__ROW3_PLAIN)) return 0;
        }
    return 1;
}

/* a row whose plain fluid cells may take the fast kernel in runs (lbm__runs3d): types
   given, not on a non-periodic y or z face, at least 3 cells long */
LBM_FN int lbm__runs_ok3d(const lbm__sweep3d *w, int y, int z) {
    const lbm_grid3d *g = w->g;
    if (!g->type || g->nx < 3) return 0;
    return (w->per[1] || (y > 0 && y < g->ny - 1)) && (w->per[2] || (z > 0 && z < g->nz - 1));
}

/* 1 where all nine rows t[0..8] hold a fluid-like cell at x */
LBM_FN unsigned lbm__open_col3d(const unsigned char *const *t, int x) {
    unsigned s = 1;
    int k;
    for (k = 0; k < 9; ++k) s &= (unsigned)lbm__fluidlike3d(t[k][x]);
    return s;
}

/* A row that is not plain (lbm__runs_ok3d): its LBM_FLUID cells in runs through the fast
   kernel where their reads need no test (the odd step: every cell off the x faces, or
   on them when x is periodic, reads its own places; the even step: the cells whose 26
   neighbours are all fluid-like), the others by the general path. The same arithmetic
   as the general path (bitwise the same numbers, THE 3D GAS). */
LBM_FN void lbm__runs3d(const lbm__sweep3d *w, int y, int z, lbm__acc3d *a) {
    const lbm_grid3d *g = w->g;
    const unsigned char *t[9], *t0;
    lbm_real *p[LBM__Q3];
    size_t base[LBM__Q3], rb = (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    unsigned cm = 0, c0 = 0, cp = 0;
    int bb[LBM__Q3], k = 0, dy, dz, x, nx = g->nx, xa = 1, xb = nx - 1;
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy) {
            int sy = y + dy, sz = z + dz;
            sy = sy < 0 ? sy + g->ny : sy >= g->ny ? sy - g->ny : sy;
            sz = sz < 0 ? sz + g->nz : sz >= g->nz ? sz - g->nz : sz;
            t[k++] = g->type + (size_t)nx * ((size_t)sy + (size_t)g->ny * (size_t)sz);
        }
    t0 = g->type + rb;
    lbm__row_places3d(w, y, z, bb, p, base);
    if (w->odd && w->per[0]) {
        xa = 0;
        xb = nx;
    }
    for (x = 0; x < xa; ++x) lbm__cell3d(w, x, y, z, a);
    if (!w->odd) {
        cm = lbm__open_col3d(t, xa - 1);
        c0 = lbm__open_col3d(t, xa);
    }
    x = xa;
    while (x < xb) {
        int xs = x;
        for (; x < xb; ++x) { /* a run */
            if (!w->odd) cp = lbm__open_col3d(t, x + 1);
            if (t0[x] != LBM_FLUID || (!w->odd && !(cm && c0 && cp))) break;
            cm = c0;
            c0 = cp;
        }
        if (x > xs) lbm__span3d(w, p, base, xs, x, a);
        if (x < xb) { /* a cell of the general path */
            lbm__cell3d(w, x, y, z, a);
            cm = c0;
            c0 = cp;
            ++x;
        }
    }
    for (x = xb; x < nx; ++x) lbm__cell3d(w, x, y, z, a);
}

/* one row of a sweep: plain rows through the fast kernel (the end cells of a row on
   non-periodic x faces by the general path), the others cell by cell */
LBM_FN void lbm__row3d(const lbm__sweep3d *w, int y, int z, lbm__acc3d *a) {
    int x, nx = w->g->nx;
    if (lbm__fast_row3d(w, y, z)) {
        if (!w->per[0]) {
            lbm__cell3d(w, 0, y, z, a);
            lbm__cell3d(w, nx - 1, y, z, a);
        }
        lbm__run3d(w, y, z, 1, nx - 1, a);
    } else if (!w->commit || !lbm__runs_ok3d(w, y, z)) {
        for (x = 0; x < nx; ++x) lbm__cell3d(w, x, y, z, a);
    } else {
        lbm__runs3d(w, y, z, a);
    }
}

/* a row whose cells may bounce a population off a solid cell or a non-periodic y or z
   face (row (y, z) or one of its eight neighbour rows holds a solid cell, or it lies on
   such a face) */
LBM_FN int lbm__row_links3d(const lbm__sweep3d *w, int y, int z) {
    const lbm_grid3d *g = w->g;
    int dy, dz;
    if ((!w->per[1] && (y == 0 || y == g->ny - 1)) || (!w->per[2] && (z == 0 || z == g->nz - 1))) return 1;
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy) {
            int sy = y + dy, sz = z + dz;
            sy = sy < 0 ? sy + g->ny : sy >= g->ny ? sy - g->ny : sy;
            sz = sz < 0 ? sz + g->nz : sz >= g->nz ? sz - g->nz : sz;
            if (w->rows[(size_t)sy + (size_t)g->ny * (size_t)sz] & LBM__ROW3_SOLID) return 1;
        }
    return 0;
}

/* 1 where one of the nine rows t[0..8] holds a solid cell at x (none without types) */
LBM_FN unsigned lbm__solid_col3d(const unsigned char *const *t, int x) {
    unsigned s = 0;
    int k;
    for (k = 0; t[0] && k < 9; ++k) s |= t[k][x] == LBM_SOLID;
    return s;
}

/* The momentum the step gives the walls (wf[0..2]) and the mass each outflow face lets
   out (wf[3 + face]), from the state before it, summed over the cells and directions in
   the order of a serial sweep (so the sums do not depend on the threads): the end cells
   of fast rows and the cells of the other rows that bounce a population, then the fast
   rows' bounced links, -c_i 2 f_-i*(x) each, direction by direction. */
LBM_FN void lbm__links3d(const lbm__sweep3d *w, double *wf) {
    const lbm_grid3d *g = w->g;
    lbm_real *loc[LBM__Q3], f[LBM__Q3], *p[LBM__Q3];
    size_t base[LBM__Q3];
    int y, z, x, i, bb[LBM__Q3], nx = g->nx;
    for (z = 0; z < g->nz; ++z)
        for (y = 0; y < g->ny; ++y) {
            size_t rb = (size_t)nx * ((size_t)y + (size_t)g->ny * (size_t)z);
            if (lbm__fast_row3d(w, y, z)) {
                int xa = w->per[0] ? 0 : 1, xb = w->per[0] ? nx : nx - 1;
                if (!w->per[0]) {
                    lbm__gather3d(w, 0, y, z, loc, f, wf);
                    lbm__gather3d(w, nx - 1, y, z, loc, f, wf);
                }
                if (!lbm__row_places3d(w, y, z, bb, p, base)) continue;
                for (i = 1; i < LBM__Q3; ++i) {
                    const lbm_real *own = w->p[lbm_opposite3d(i)] + rb;
                    double m = 0;
                    if (!bb[i]) continue;
                    for (x = xa; x < xb; ++x) m += (double)own[x];
                    wf[0] -= 2 * lbm_cx3d(i) * m;
                    wf[1] -= 2 * lbm_cy3d(i) * m;
                    wf[2] -= 2 * lbm_cz3d(i) * m;
                }
            } else if (lbm__row_links3d(w, y, z)) {
                /* only the cells with a solid cell among the 27 around them or on a face
                   bounce (the others add nothing): a column's flag over the nine rows */
                const unsigned char *t[9];
                unsigned cm, c0, cp;
                int k = 0, dy, dz, edge = (!w->per[1] && (y == 0 || y == g->ny - 1)) ||
                                          (!w->per[2] && (z == 0 || z == g->nz - 1));
                for (dz = -1; dz <= 1; ++dz)
                    for (dy = -1; dy <= 1; ++dy) {
                        int sy = y + dy, sz = z + dz;
                        sy = sy < 0 ? sy + g->ny : sy >= g->ny ? sy - g->ny : sy;
                        sz = sz < 0 ? sz + g->nz : sz >= g->nz ? sz - g->nz : sz;
                        t[k++] = g->type ? g->type + (size_t)nx * ((size_t)sy + (size_t)g->ny * (size_t)sz) : NULL;
                    }
                cm = lbm__solid_col3d(t, nx - 1);
                c0 = lbm__solid_col3d(t, 0);
                for (x = 0; x < nx; ++x) {
                    cp = lbm__solid_col3d(t, x + 1 < nx ? x + 1 : 0);
                    if ((edge || cm || c0 || cp || (!w->per[0] && (x == 0 || x == nx - 1))) &&
                        lbm__fluidlike3d(lbm__type3d(g, rb + (size_t)x)))
                        lbm__gather3d(w, x, y, z, loc, f, wf);
                    cm = c0;
                    c0 = cp;
                }
            } else if (!w->per[0]) {
                if (lbm__fluidlike3d(lbm__type3d(g, rb))) lbm__gather3d(w, 0, y, z, loc, f, wf);
                if (nx > 1 && lbm__fluidlike3d(lbm__type3d(g, rb + (size_t)nx - 1)))
                    lbm__gather3d(w, nx - 1, y, z, loc, f, wf);
            }
        }
}

/* The cells next to a moving wall face, tried in the order of a sweep (the only cells
   that add terms of their own to what they gather). */
LBM_FN void lbm__moving_pass3d(const lbm__sweep3d *w, lbm__acc3d *a) {
    const lbm_grid3d *g = w->g;
    int y, z, x, mx0 = lbm__moving_wall3d(g, 0), mx1 = lbm__moving_wall3d(g, 1);
    for (z = 0; z < g->nz; ++z)
        for (y = 0; y < g->ny; ++y) {
            if ((y == 0 && lbm__moving_wall3d(g, 2)) || (y == g->ny - 1 && lbm__moving_wall3d(g, 3)) ||
                (z == 0 && lbm__moving_wall3d(g, 4)) || (z == g->nz - 1 && lbm__moving_wall3d(g, 5))) {
                for (x = 0; x < g->nx; ++x) lbm__cell3d(w, x, y, z, a);
                continue;
            }
            if (mx0) lbm__cell3d(w, 0, y, z, a);
            if (mx1 && (g->nx > 1 || !mx0)) lbm__cell3d(w, g->nx - 1, y, z, a);
        }
}

/* 1 when no cell whose sources are all stored populations (every cell but those next to
   a moving wall face) can fail this step, as lbm__range_safe in 2D: every population of
   the fluid-like cells in [lo, hi], lo > 0, so a cell gathers rho >= lo > 0 and |u| <= U
   = 3 + 2 |F| / lo, the spheres' surfaces move at most vs; with V = max(U, vs) every
   intermediate of a collision (BGK, TRT, Guo, partially saturated) stays below Z = 1e5
   (hi + |F|) (1 + V)^2, which must stay 1e4 times below the largest real (and, times
   the cells and the arm, the sums of the spheres' forces and torques below the largest
   double). */
LBM_FN int lbm__range_safe3d(const lbm_grid3d *g) {
    double lo = g->store.lo, hi = g->store.hi, U, V, Z, vs = 0, arm;
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    double F = fabs((double)g->force[0]) + fabs((double)g->force[1]) + fabs((double)g->force[2]);
    const lbm_spheres3d *s = g->spheres;
    int q;
    if (!g->store.cert || !(lo > 0) || !(hi >= lo) || !(hi <= big) || !(lo * big >= 1e6)) return 0;
    arm = (double)g->nx + (double)g->ny + (double)g->nz;
    for (q = 0; s && q < s->n; ++q) {
        double r = fabs((double)s->x[q]) + fabs((double)s->y[q]) + fabs((double)s->z[q]) + (double)g->nx +
                   (double)g->ny + (double)g->nz;
        double v = (s->vx ? fabs((double)s->vx[q]) : 0) + (s->vy ? fabs((double)s->vy[q]) : 0) +
                   (s->vz ? fabs((double)s->vz[q]) : 0) +
                   ((s->wx ? fabs((double)s->wx[q]) : 0) + (s->wy ? fabs((double)s->wy[q]) : 0) +
                    (s->wz ? fabs((double)s->wz[q]) : 0)) * r;
        if (r > arm) arm = r;
        if (!(v <= vs)) vs = v;
    }
    U = 3 + 2 * F / lo;
    V = U > vs ? U : vs;
    if (!(V <= 1e7)) return 0;
    Z = 1e5 * (hi + F) * (1 + V) * (1 + V);
    return Z <= 1e-4 * big && Z * (2 + 2 * arm) * (double)lbm_cells3d(g->nx, g->ny, g->nz) <= 1e-4 * DBL_MAX;
}

/* the sphere forces and torques of a step that succeeds, from the state before it (the
   same arithmetic as the step's), summed over the cells in their order */
LBM_FN void lbm__sphere_forces3d(const lbm__sweep3d *w) {
    const lbm_grid3d *g = w->g;
    const lbm_spheres3d *s = g->spheres;
    int q, x, y, z;
    for (q = 0; q < s->n; ++q) s->fx[q] = s->fy[q] = s->fz[q] = s->tx[q] = s->ty[q] = s->tz[q] = 0;
    if (!g->type) return;
    for (z = 0; z < g->nz; ++z)
        for (y = 0; y < g->ny; ++y) {
            size_t c = (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
            if (!(w->rows[(size_t)y + (size_t)g->ny * (size_t)z] & LBM__ROW3_PARTIAL)) continue;
            for (x = 0; x < g->nx; ++x, ++c) {
                lbm_real f[LBM__Q3], *loc[LBM__Q3], rho;
                double F[3], r[3];
                if (g->type[c] != LBM_PARTIAL) continue;
                q = g->psm_owner[c];
                lbm__gather3d(w, x, y, z, loc, f, NULL);
                lbm__psm3d(w, x, y, z, c, f, &rho, F, r);
                s->fx[q] += (lbm_real)F[0];
                s->fy[q] += (lbm_real)F[1];
                s->fz[q] += (lbm_real)F[2];
                s->tx[q] += (lbm_real)(r[1] * F[2] - r[2] * F[1]);
                s->ty[q] += (lbm_real)(r[2] * F[0] - r[0] * F[2]);
                s->tz[q] += (lbm_real)(r[0] * F[1] - r[1] * F[0]);
            }
        }
}

/* One fused stream-and-collide step, in place (THE 3D GAS): plain-fluid rows through the
   fast kernel, the rest cell by cell. Checks first, then tries what may fail without
   writing (the cells next to a moving wall face when the range shows that no other cell
   can fail, else every cell) and writes only a step that succeeds. Fails with nothing
   changed (the state, the budgets, steps, the spheres' forces): LBM_ERR_BAD_TAU,
   INVALID_ARGUMENT, NON_FINITE, BAD_EDGE (parameters, faces, spheres), BAD_CELL_TYPE
   (a type or a partial cell's sphere or fraction), UNSTABLE (a density <= 0),
   NON_FINITE (a new population or the wall force), CAPACITY (steps at LONG_MAX). */
LBM_FN int lbm_step3d(lbm_grid3d *g) {
    lbm__sweep3d w;
    lbm__acc3d a;
    unsigned char *rows;
    lbm_real lo, hi;
    double wf[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}; /* wall force, then each face's outflow */
    long where = -1, nr;
    int st = lbm__check_views3d(g), i, bad = LBM_OK, y, z;
    if (st) return st;
    st = lbm__check_params3d(g);
    if (st) return st;
    if (g->steps == LONG_MAX) return LBM_ERR_CAPACITY;
    rows = lbm__rows3d(g);
    st = lbm__scan3d(g, rows, &where);
    if (st) return st;
    lbm__prescan3d(g, rows);
    w.g = g;
    w.k = lbm__coll3d_make(g);
    w.tm = (double)g->tau - 0.5;
    for (i = 0; i < LBM__Q3; ++i) {
        w.p[i] = lbm__pop3d(g, i);
        w.off[i] = lbm_cx3d(i) + (long)g->nx * (lbm_cy3d(i) + (long)g->ny * lbm_cz3d(i));
    }
    for (i = 0; i < 3; ++i) w.per[i] = g->face[2 * i].kind == LBM_FACE_PERIODIC;
    w.odd = g->store.odd;
    w.commit = 0;
    w.rows = rows;
    w.oq = lbm__faces3d(g);
    for (i = 0; i < 6; ++i)
        if (g->face[i].kind == LBM_FACE_OUTFLOW) break;
    if (i < 6) lbm__gather_faces3d(g, w.per, lbm__faces3d(g));
    lbm__links3d(&w, wf);
    lbm__acc_init3d(&a);
    if (lbm__range_safe3d(g)) {
        lbm__moving_pass3d(&w, &a);
        bad = a.bad;
    } else {
        for (z = 0; z < g->nz; ++z)
            for (y = 0; y < g->ny; ++y) lbm__row3d(&w, y, z, &a);
        bad = a.bad;
        for (i = 0; i < LBM__LANES3; ++i) {
            if (!(a.lo[i] > 0) && bad != LBM_ERR_UNSTABLE) bad = LBM_ERR_UNSTABLE;
            if (a.nf[i] != 0 && !bad) bad = LBM_ERR_NON_FINITE;
        }
    }
    if (bad) return bad;
    for (i = 0; i < 9; ++i)
        if (!lbm__finite(wf[i]) || (i >= 3 && !lbm__finite(g->outflow[i - 3] + wf[i]))) return LBM_ERR_NON_FINITE;
    if (g->spheres && g->spheres->n > 0) lbm__sphere_forces3d(&w);
    /* the step succeeds: write it, rows shared among the threads */
    w.commit = 1;
    lo = (lbm_real)HUGE_VAL;
    hi = -(lbm_real)HUGE_VAL;
    nr = (long)g->ny * (long)g->nz;
    LBM__OMP(omp parallel)
    {
        lbm__acc3d t;
        long r;
        int j;
        lbm__acc_init3d(&t);
        LBM__OMP(omp for schedule(static))
        for (r = 0; r < nr; ++r) lbm__row3d(&w, (int)(r % g->ny), (int)(r / g->ny), &t);
        LBM__OMP(omp critical(lbm__range3d))
        {
            for (j = 0; j < LBM__LANES3; ++j) {
                if (t.vlo[j] < lo) lo = t.vlo[j];
                if (t.vhi[j] > hi) hi = t.vhi[j];
            }
        }
    }
    for (i = 0; i < 6; ++i) g->outflow[i] += wf[3 + i];
    g->wall_force[0] = wf[0];
    g->wall_force[1] = wf[1];
    g->wall_force[2] = wf[2];
    g->steps++;
    g->store.odd = !g->store.odd;
    g->store.cert = 1;
    g->store.lo = (double)lo;
    g->store.hi = (double)hi;
    return LBM_OK;
}

/* ---- spheres: the partially saturated map ---------------------------------------------------- */

/* the fraction of the unit cube centred at offset (dx, dy, dz) from a sphere's centre that
   lies inside the sphere of radius R: 0 or 1 away from the surface, else from 8 x 8 x 8
   sub-cell centres */
LBM_FN double lbm__cube_fraction3d(double dx, double dy, double dz, double R) {
    double d[3], near = 0, far = 0, R2 = R * R;
    int a, b, k, cnt = 0;
    d[0] = dx;
    d[1] = dy;
    d[2] = dz;
    for (a = 0; a < 3; ++a) {
        double m = fabs(d[a]) - 0.5, M = fabs(d[a]) + 0.5;
        if (m > 0) near += m * m;
        far += M * M;
    }
    if (near >= R2) return 0;
    if (far <= R2) return 1;
    for (a = 0; a < 8; ++a) {
        double px = dx + (a + 0.5) / 8 - 0.5, hx = R2 - px * px;
        if (hx <= 0) continue;
        for (b = 0; b < 8; ++b) {
            double py = dy + (b + 0.5) / 8 - 0.5, hy = hx - py * py;
            if (hy <= 0) continue;
            for (k = 0; k < 8; ++k) {
                double pz = dz + (k + 0.5) / 8 - 0.5;
                cnt += pz * pz < hy;
            }
        }
    }
    return cnt / 512.0;
}

/* the spheres lbm_psm_map3d can map: arrays there, finite, radii >= 0 */
LBM_FN int lbm__spheres_ok3d(const lbm_spheres3d *s) {
    int q;
    if (!s || s->n < 0) return LBM_ERR_INVALID_ARGUMENT;
    if (s->n > 0 && (!s->x || !s->y || !s->z || !s->r)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < s->n; ++q) {
        if (!lbm__finite_r(s->x[q]) || !lbm__finite_r(s->y[q]) || !lbm__finite_r(s->z[q]) ||
            !lbm__finite_r(s->r[q]))
            return LBM_ERR_NON_FINITE;
        if (!(s->r[q] >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}

/* Spheres -> LBM_PARTIAL cells: every LBM_PARTIAL cell of type is set back to
   LBM_FLUID (frac 0, owner -1 everywhere), then each fluid cell a sphere covers in part
   or in full gets the covered fraction of its unit cube (lbm__cube_fraction3d; where two
   spheres meet a cell, the larger fraction and its sphere, the first on a tie), type
   LBM_PARTIAL, and the grid takes type, frac, owner and s (g->type, g->psm_frac,
   g->psm_owner, g->spheres). Periodic axes wrap (nearest image), wall faces clip.
   Nothing is written on failure (INVALID_ARGUMENT: a NULL array or grid, a radius < 0;
   NON_FINITE; WORK_SIZE). With OpenMP the layers of z are cut into bands, each cleared
   and marked by one thread, every band taking the spheres in their order (so a cell
   sees the same spheres in the same order for any number of threads). The types it
   changes are fluid-like before and after: the layout of the populations stays. */
LBM_FN int lbm_psm_map3d(lbm_grid3d *g, const lbm_spheres3d *s, unsigned char *type, lbm_real *frac, int *owner) {
    int st = lbm__check_views3d(g), b, nb = 1;
    if (st) return st;
    if (!type || !frac || !owner) return LBM_ERR_INVALID_ARGUMENT;
    st = lbm__spheres_ok3d(s);
    if (st) return st;
#if defined(_OPENMP)
    nb = omp_get_max_threads(); /* a band per thread, each looking at every sphere */
    if (nb > g->nz) nb = g->nz;
    if (nb < 1) nb = 1;
#endif
    LBM__OMP(omp parallel for schedule(static))
    for (b = 0; b < nb; ++b) {
        size_t c, c0, c1, layer = (size_t)g->nx * (size_t)g->ny;
        int z0, z1, q;
        lbm__band(g->nz, b, nb, &z0, &z1);
        c0 = layer * (size_t)z0;
        c1 = layer * (size_t)z1;
        for (c = c0; c < c1; ++c) {
            if (type[c] == LBM_PARTIAL) type[c] = LBM_FLUID;
            frac[c] = 0;
            owner[c] = -1;
        }
        for (q = 0; q < s->n; ++q) {
            double X[3], R = (double)s->r[q];
            int lo[3], hi[3], nn[3], per[3], a, i, j, k;
            X[0] = (double)s->x[q];
            X[1] = (double)s->y[q];
            X[2] = (double)s->z[q];
            nn[0] = g->nx;
            nn[1] = g->ny;
            nn[2] = g->nz;
            for (a = 0; a < 3; ++a) {
                per[a] = g->face[2 * a].kind == LBM_FACE_PERIODIC;
                if (per[a]) X[a] = lbm__wrap(X[a], nn[a]);
                if (!lbm__cell_range(X[a], R, nn[a], per[a], &lo[a], &hi[a])) {
                    lo[a] = 1;
                    hi[a] = 0;
                }
            }
            for (k = lo[2]; k <= hi[2]; ++k) {
                int ck = ((k % nn[2]) + nn[2]) % nn[2];
                if (ck < z0 || ck >= z1) continue;
                for (j = lo[1]; j <= hi[1]; ++j)
                    for (i = lo[0]; i <= hi[0]; ++i) {
                        int ci = ((i % nn[0]) + nn[0]) % nn[0], cj = ((j % nn[1]) + nn[1]) % nn[1];
                        double e;
                        c = (size_t)ci + (size_t)nn[0] * ((size_t)cj + (size_t)nn[1] * (size_t)ck);
                        if (type[c] != LBM_FLUID && type[c] != LBM_PARTIAL) continue;
                        e = lbm__cube_fraction3d(i - X[0], j - X[1], k - X[2], R);
                        if (!(e > 0) || !(e > (double)frac[c])) continue;
                        type[c] = LBM_PARTIAL;
                        frac[c] = (lbm_real)e;
                        owner[c] = q;
                    }
            }
        }
    }
    g->type = type;
    g->psm_frac = frac;
    g->psm_owner = owner;
    g->spheres = s;
    return LBM_OK;
}

/* ---- mass sources, moments, stats --------------------------------------------------------- */

/* n amounts dm[k] added at fluid-like cells cell[k] as the rest equilibrium w_i dm (f_0
   takes dm minus the other eighteen: the 19 increments sum to dm), to g->added. Every
   entry checked first: LBM_ERR_INVALID_ARGUMENT (NULL arrays, n < 0, a cell out of range
   or not fluid-like), LBM_ERR_NON_FINITE (an amount, or the budget), nothing written. */
LBM_FN int lbm_add_mass3d(lbm_grid3d *g, int n, const long *cell, const lbm_real *dm) {
    size_t nc;
    double sum = 0;
    int k, i, st = lbm__check_views3d(g);
    if (st) return st;
    if (n < 0 || (n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    nc = lbm_cells3d(g->nx, g->ny, g->nz);
    for (k = 0; k < n; ++k) {
        if (cell[k] < 0 || (size_t)cell[k] >= nc || !lbm__fluidlike3d(lbm__type3d(g, (size_t)cell[k])))
            return LBM_ERR_INVALID_ARGUMENT;
        if (!lbm__finite_r(dm[k])) return LBM_ERR_NON_FINITE;
        sum += (double)dm[k];
    }
    if (!lbm__finite(g->added + sum)) return LBM_ERR_NON_FINITE;
    for (k = 0; k < n; ++k) {
        lbm_real rest = dm[k], *loc[LBM__Q3], f[LBM__Q3];
        size_t c = (size_t)cell[k];
        lbm__locs3d(g, c, loc);
        for (i = 1; i < LBM__Q3; ++i) {
            lbm_real a = lbm_weight3d(i) * dm[k];
            *loc[i] += a;
            rest -= a;
        }
        *loc[0] += rest;
        if (!lbm__mask3d(g)[c]) continue; /* as lbm__touch3d: the range holds fluid-like cells */
        for (i = 0; i < LBM__Q3; ++i) f[i] = *loc[i];
        lbm__widen3d(g, f, LBM__Q3);
    }
    g->added += sum;
    return LBM_OK;
}

/* ---- coupling spheres and gas: releases, the gas next to each sphere, covered cells ---------- */

/* The neighbourhood of a sphere (COUPLING PARTICLES AND GAS in 3D, THE 3D GAS): the
   fluid-like cells whose centre lies within R of (X, Y, Z) (nearest image on a periodic
   axis: the distance is taken from the unwrapped index of the box), weight 1 - eps, fully
   covered cells left out. The cells come x fastest, then y, then z. */
typedef struct lbm__nb3d {
    const lbm_grid3d *g;
    double X[3], R;
    int lo[3], hi[3], i, j, k, empty;
} lbm__nb3d;

LBM_FN void lbm__nb3d_start(lbm__nb3d *it, const lbm_grid3d *g, double X, double Y, double Z, double R) {
    int a, nn[3];
    nn[0] = g->nx;
    nn[1] = g->ny;
    nn[2] = g->nz;
    it->g = g;
    it->X[0] = X;
    it->X[1] = Y;
    it->X[2] = Z;
    it->R = R;
    it->empty = 0;
    for (a = 0; a < 3; ++a) {
        int per = g->face[2 * a].kind == LBM_FACE_PERIODIC;
        if (per) it->X[a] = lbm__wrap(it->X[a], nn[a]);
        if (!lbm__cell_range(it->X[a], R, nn[a], per, &it->lo[a], &it->hi[a])) it->empty = 1;
    }
    it->i = it->lo[0];
    it->j = it->lo[1];
    it->k = it->lo[2];
}

/* the next cell of the walk and its weight; 0 when there is none */
LBM_FN int lbm__nb3d_next(lbm__nb3d *it, size_t *cell, double *w) {
    const lbm_grid3d *g = it->g;
    double R2 = it->R * it->R;
    if (it->empty) return 0;
    for (; it->k <= it->hi[2]; ++it->k, it->j = it->lo[1]) {
        double dz = it->k - it->X[2];
        for (; it->j <= it->hi[1]; ++it->j, it->i = it->lo[0]) {
            double dy = it->j - it->X[1], h2 = R2 - dy * dy - dz * dz;
            if (h2 < 0) continue;
            while (it->i <= it->hi[0]) {
                int i = it->i++, t;
                double dx = i - it->X[0], e;
                size_t c;
                if (dx * dx > h2) continue;
                c = (size_t)lbm__axis(i, g->nx) +
                    (size_t)g->nx * ((size_t)lbm__axis(it->j, g->ny) + (size_t)g->ny * (size_t)lbm__axis(it->k, g->nz));
                t = lbm__type3d(g, c);
                if (!lbm__fluidlike3d(t)) continue;
                e = t == LBM_PARTIAL ? (double)g->psm_frac[c] : 0;
                if (!(e < 1)) continue;
                *cell = c;
                *w = 1 - e;
                return 1;
            }
        }
    }
    return 0;
}

/* the fluid-like cell holding the point (nearest cell centre), if any */
LBM_FN int lbm__centre_cell3d(const lbm_grid3d *g, const double *X, size_t *cell) {
    double f[3];
    int a, nn[3];
    nn[0] = g->nx;
    nn[1] = g->ny;
    nn[2] = g->nz;
    for (a = 0; a < 3; ++a) {
        int per = g->face[2 * a].kind == LBM_FACE_PERIODIC;
        f[a] = floor((per ? lbm__wrap(X[a], nn[a]) : X[a]) + 0.5);
        if (per && f[a] >= nn[a]) f[a] = 0;
        if (!(f[a] >= 0 && f[a] < nn[a])) return 0;
    }
    *cell = (size_t)f[0] + (size_t)nn[0] * ((size_t)f[1] + (size_t)nn[1] * (size_t)f[2]);
    return lbm__fluidlike3d(lbm__type3d(g, *cell));
}

/* the density of cell c, summed in double */
LBM_FN double lbm__rho3d(const lbm_grid3d *g, size_t c) {
    lbm_real *loc[LBM__Q3];
    double r = 0;
    int i;
    lbm__locs3d(g, c, loc);
    for (i = 0; i < LBM__Q3; ++i) r += (double)*loc[i];
    return r;
}

/* the common checks of lbm_release3d and lbm_sample3d: the grid, the sphere arrays, a
   finite reach >= 0, psm_frac wherever a cell is LBM_PARTIAL */
LBM_FN int lbm__check_coupling3d(const lbm_grid3d *g, const lbm_spheres3d *s, lbm_real reach) {
    int st = lbm__check_views3d(g);
    if (st) return st;
    if (!s || s->n < 0 || (s->n > 0 && (!s->x || !s->y || !s->z || !s->r))) return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(reach)) return LBM_ERR_NON_FINITE;
    if (!(reach >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    if (g->type && !g->psm_frac) {
        size_t n = lbm_cells3d(g->nx, g->ny, g->nz), c;
        for (c = 0; c < n; ++c)
            if (g->type[c] == LBM_PARTIAL) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}
/* sphere q's centre and radius: finite (LBM_ERR_NON_FINITE), radius >= 0 */
LBM_FN int lbm__check_sphere3d(const lbm_spheres3d *s, int q) {
    if (!lbm__finite_r(s->x[q]) || !lbm__finite_r(s->y[q]) || !lbm__finite_r(s->z[q]) || !lbm__finite_r(s->r[q]))
        return LBM_ERR_NON_FINITE;
    return s->r[q] >= 0 ? LBM_OK : LBM_ERR_INVALID_ARGUMENT;
}

/* Entries the source list of lbm_release3d needs at most for these spheres on this grid,
   wherever they sit: per sphere the cells of its box (2 (r + reach) + 6 a side, at most
   the grid's). 0 for invalid arguments or a count beyond size_t. */
LBM_FN size_t lbm_release_capacity3d(const lbm_grid3d *g, const lbm_spheres3d *s, lbm_real reach) {
    size_t sum = 0;
    int q, a;
    if (!g || lbm_cells3d(g->nx, g->ny, g->nz) == 0 || !s || s->n < 0 || (s->n > 0 && !s->r) || !(reach >= 0) ||
        !lbm__finite_r(reach))
        return 0;
    for (q = 0; q < s->n; ++q) {
        double side = floor(2 * ((double)s->r[q] + (double)reach)) + 6;
        size_t b[3], m;
        int nn[3];
        nn[0] = g->nx;
        nn[1] = g->ny;
        nn[2] = g->nz;
        if (!(side >= 0) || !lbm__finite(side)) return 0;
        for (a = 0; a < 3; ++a) b[a] = side < nn[a] ? (size_t)side : (size_t)nn[a];
        m = b[0] * b[1] * b[2]; /* at most the grid's cells: no overflow (lbm_cells3d) */
        if (m > ((size_t)-1) - sum) return 0;
        sum += m;
    }
    return sum;
}

/* Appends sphere (X, R)'s share of an amount to the source list (cell, dm; *m used of
   cap): its neighbourhood's cells in proportion to their weights, or the centre cell. */
LBM_FN int lbm__release_one3d(const lbm_grid3d *g, const double *X, double R, lbm_real amount, long *cell,
                              lbm_real *dm, size_t cap, size_t *m) {
    size_t count = 0, c, k, k0 = *m;
    double w, ws = 0;
    lbm__nb3d it;
    lbm__nb3d_start(&it, g, X[0], X[1], X[2], R);
    while (lbm__nb3d_next(&it, &c, &w)) {
        if (*m >= cap) return LBM_ERR_CAPACITY;
        cell[*m] = (long)c;
        dm[(*m)++] = (lbm_real)w;
        ws += w;
        ++count;
    }
    if (count == 0) {
        if (!lbm__centre_cell3d(g, X, &c)) return LBM_ERR_NO_FLUID;
        if (*m >= cap) return LBM_ERR_CAPACITY;
        cell[*m] = (long)c;
        dm[(*m)++] = amount;
        return LBM_OK;
    }
    for (k = k0; k < *m; ++k) {
        c = (size_t)cell[k];
        w = 1 - (lbm__type3d(g, c) == LBM_PARTIAL ? (double)g->psm_frac[c] : 0);
        dm[k] = (lbm_real)((double)amount * w / ws);
    }
    return LBM_OK;
}

/* Each sphere's released gas into the fluid, as lbm_release in 2D: amount[q] (lattice
   mass; 0: sphere q releases nothing; negative: it takes gas back) spread over sphere
   q's neighbourhood (fluid-like cells within r_q + reach of its centre) in proportion to
   the weights 1 - eps, as one lbm_add_mass3d (rest equilibrium, counted in g->added).
   cell[] and dm[] (cap entries each, at least lbm_release_capacity3d(g, s, reach);
   scratch, their contents undefined after the call) hold the source list. On failure
   nothing in the grid changes: LBM_ERR_NON_FINITE (an amount, centre or radius of a
   releasing sphere, or the result), LBM_ERR_NO_FLUID (a releasing sphere with no fluid
   cell within reach nor at its centre), LBM_ERR_CAPACITY (cap too small, or more than
   INT_MAX entries), LBM_ERR_INVALID_ARGUMENT. */
LBM_FN int lbm_release3d(lbm_grid3d *g, const lbm_spheres3d *s, lbm_real reach, const lbm_real *amount, long *cell,
                         lbm_real *dm, size_t cap) {
    size_t m = 0;
    int q, st = lbm__check_coupling3d(g, s, reach);
    if (st) return st;
    if (!amount || (s->n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < s->n; ++q) {
        if (amount[q] == 0) continue;
        if (!lbm__finite_r(amount[q])) return LBM_ERR_NON_FINITE;
        if ((st = lbm__check_sphere3d(s, q)) != LBM_OK) return st;
    }
    for (q = 0; q < s->n; ++q) {
        double X[3];
        if (amount[q] == 0) continue;
        X[0] = (double)s->x[q];
        X[1] = (double)s->y[q];
        X[2] = (double)s->z[q];
        st = lbm__release_one3d(g, X, (double)s->r[q] + (double)reach, amount[q], cell, dm, cap, &m);
        if (st) return st;
    }
    if (m > (size_t)INT_MAX) return LBM_ERR_CAPACITY;
    return lbm_add_mass3d(g, (int)m, cell, dm);
}

/* The weighted mean of rho - rho0 over sphere q's neighbourhood (lbm_sample3d) */
LBM_FN double lbm__sample_one3d(const lbm_grid3d *g, const lbm_spheres3d *s, int q, lbm_real reach, lbm_real rho0) {
    double X[3], acc = 0, ws = 0, w;
    size_t count = 0, c;
    lbm__nb3d it;
    X[0] = (double)s->x[q];
    X[1] = (double)s->y[q];
    X[2] = (double)s->z[q];
    lbm__nb3d_start(&it, g, X[0], X[1], X[2], (double)s->r[q] + (double)reach);
    while (lbm__nb3d_next(&it, &c, &w)) {
        acc += w * (lbm__rho3d(g, c) - (double)rho0);
        ws += w;
        ++count;
    }
    if (count == 0 && lbm__centre_cell3d(g, X, &c)) {
        acc = lbm__rho3d(g, c) - (double)rho0;
        ws = 1;
        count = 1;
    }
    return count > 0 && ws > 0 ? acc / ws : 0;
}

/* The gas next to each sphere, as lbm_sample in 2D: excess[q] = the weighted mean of
   rho - rho0 over sphere q's neighbourhood (the cells and weights of lbm_release3d; the
   cell at its centre when there is none; 0 when that is not fluid either), for the
   spheres with active[q] != 0 (active NULL: all); the others get 0. Densities summed in
   double, rho0 taken off cell by cell. Nothing is written when the checks of
   lbm_release3d fail. A mean that is not finite in lbm_real (rho0 or the densities near
   the largest real) gives LBM_ERR_NON_FINITE with every excess[q] set to 0 (the output
   is written in one pass, as lbm_get_stats3d zeroes its own on failure). */
LBM_FN int lbm_sample3d(const lbm_grid3d *g, const lbm_spheres3d *s, lbm_real reach, lbm_real rho0,
                        const unsigned char *active, lbm_real *excess) {
    double big = sizeof(lbm_real) == sizeof(float) ? (double)FLT_MAX : DBL_MAX;
    int q, st = lbm__check_coupling3d(g, s, reach);
    if (st) return st;
    if (s->n > 0 && !excess) return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(rho0)) return LBM_ERR_NON_FINITE;
    for (q = 0; q < s->n; ++q)
        if ((!active || active[q]) && (st = lbm__check_sphere3d(s, q)) != LBM_OK) return st;
    for (q = 0; q < s->n; ++q) {
        double m = active && !active[q] ? 0 : lbm__sample_one3d(g, s, q, reach, rho0);
        if (!(fabs(m) <= big)) {
            for (q = 0; q < s->n; ++q) excess[q] = 0;
            return LBM_ERR_NON_FINITE;
        }
        excess[q] = (lbm_real)m;
    }
    return LBM_OK;
}

/* Turns fluid-like cell `cell` into LBM_SOLID (a wall advancing over it; type must be
   g->type), as lbm_cover_cell in 2D: its mass minus `drop` goes to the fluid-like cell
   `to` as a source (lbm_add_mass3d, counted in g->added), its whole mass to g->removed,
   so that mass(t) = mass(0) + added - removed - outflow closes; its populations become
   0. Nothing is changed on failure (LBM_ERR_INVALID_ARGUMENT: an index out of range,
   cell == to, either not fluid-like, type not g->type; LBM_ERR_NON_FINITE). */
LBM_FN int lbm_cover_cell3d(lbm_grid3d *g, unsigned char *type, long cell, long to, lbm_real drop) {
    size_t n;
    double rho, removed;
    lbm_real ex;
    int i, st = lbm__check_views3d(g);
    if (st) return st;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    if (!type || type != g->type || cell < 0 || to < 0 || (size_t)cell >= n || (size_t)to >= n || cell == to ||
        !lbm__fluidlike3d(type[cell]) || !lbm__fluidlike3d(type[to]))
        return LBM_ERR_INVALID_ARGUMENT;
    if (!lbm__finite_r(drop)) return LBM_ERR_NON_FINITE;
    rho = lbm__rho3d(g, (size_t)cell);
    removed = g->removed + rho;
    ex = (lbm_real)(rho - (double)drop);
    if (!lbm__finite(removed)) return LBM_ERR_NON_FINITE;
    st = lbm_add_mass3d(g, 1, &to, &ex);
    if (st) return st;
    for (i = 0; i < LBM__Q3; ++i) *lbm__at3d(g, (size_t)cell, i) = 0;
    type[cell] = LBM_SOLID;
    g->removed = removed;
    return LBM_OK;
}

/* rho, ux, uy, uz per cell (any may be NULL). Fluid-like cells: rho = sum f, rho u =
   sum c f - F/2 (f post-collision); solid cells: 0. */
LBM_FN int lbm_moments3d(const lbm_grid3d *g, lbm_real *rho, lbm_real *ux, lbm_real *uy, lbm_real *uz) {
    size_t n, c;
    int i, st = lbm__check_views3d(g);
    if (st) return st;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        lbm_real r = 0, j[3] = {0, 0, 0}, f[LBM__Q3];
        if (lbm__fluidlike3d(lbm__type3d(g, c))) {
            lbm__pops3d(g, c, f);
            for (i = 0; i < LBM__Q3; ++i) {
                r += f[i];
                j[0] += (lbm_real)lbm_cx3d(i) * f[i];
                j[1] += (lbm_real)lbm_cy3d(i) * f[i];
                j[2] += (lbm_real)lbm_cz3d(i) * f[i];
            }
            for (i = 0; i < 3; ++i) j[i] = (j[i] - (lbm_real)0.5 * g->force[i]) / r;
        }
        if (rho) rho[c] = r;
        if (ux) ux[c] = j[0];
        if (uy) uy[c] = j[1];
        if (uz) uz[c] = j[2];
    }
    return LBM_OK;
}

/* lbm_get_stats for a 3D grid: the mass (compensated sum over the fluid-like cells), the
   density range, max |u|, Mach, tau and nu. On failure *s is zeroed. */
LBM_FN int lbm_get_stats3d(const lbm_grid3d *g, lbm_stats *s) {
    size_t n, c;
    int i, st = lbm__check_views3d(g);
    double u2max = 0, comp = 0;
    if (!s) return LBM_ERR_INVALID_ARGUMENT;
    s->mass = s->rho_min = s->rho_max = s->u_max = s->mach = s->tau = s->nu = 0;
    if (st) return st;
    s->rho_min = HUGE_VAL;
    s->rho_max = -HUGE_VAL;
    n = lbm_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        double r = 0, j[3] = {0, 0, 0}, u2 = 0;
        lbm_real f[LBM__Q3];
        if (!lbm__fluidlike3d(lbm__type3d(g, c))) continue;
        lbm__pops3d(g, c, f);
        for (i = 0; i < LBM__Q3; ++i) {
            double fi = (double)f[i];
            r += fi;
            j[0] += lbm_cx3d(i) * fi;
            j[1] += lbm_cy3d(i) * fi;
            j[2] += lbm_cz3d(i) * fi;
            lbm__sum_add(&s->mass, &comp, fi);
        }
        if (r < s->rho_min) s->rho_min = r;
        if (r > s->rho_max) s->rho_max = r;
        for (i = 0; i < 3; ++i) {
            double u = (j[i] - 0.5 * (double)g->force[i]) / r;
            u2 += u * u;
        }
        if (!(u2 <= u2max)) u2max = u2;
    }
    if (lbm__finite(s->mass)) s->mass += comp;
    s->u_max = sqrt(u2max);
    s->mach = s->u_max / sqrt(LBM_CS2);
    s->tau = (double)g->tau;
    s->nu = LBM_CS2 * ((double)g->tau - 0.5);
    return LBM_OK;
}

/* the 3D section's internal macros end here */
#undef LBM__Q3
#undef LBM__PAD3
#undef LBM__D3Q19_PAIRS
#undef LBM__COLL3
#undef LBM__CF3_1
#undef LBM__CF3_3
#undef LBM__CF3_5
#undef LBM__CF3_7
#undef LBM__CF3_9
#undef LBM__CF3_11
#undef LBM__CF3_13
#undef LBM__CF3_15
#undef LBM__CF3_17
#undef LBM__TK_MAGIC
#undef LBM__COLL3_P
#undef LBM__COLL3_Q
#undef LBM__COLLIDE3
#undef LBM__LANES3
#undef LBM__P19
#undef LBM__R19
#undef LBM__LD3
#undef LBM__MIN4
#undef LBM__MAX4
#undef LBM__AA3_BODY
#undef LBM__TRIAL3_BODY

/* internal macros end here */
#undef LBM__STATUS_LIST
#undef LBM__RESTRICT
#undef LBM__ALIGN
#undef LBM__PAD
#undef LBM__PAIR
#undef LBM__PAIR_NF
#undef LBM__COLLIDE
#undef LBM__COLLIDE_NF
#undef LBM__BLOCK
#undef LBM__KPARAMS
#undef LBM__MIN
#undef LBM__MAX
#undef LBM__COMMIT_BODY
#undef LBM__TRIAL_BODY
#undef LBM__LANES
#undef LBM__FLUIDLIKE_BITS
#undef LBM__OMP

#endif /* LBM_H */

/*
MIT License

Copyright (c) 2026 the coaldiff authors

Permission is hereby granted, free of charge, to any person obtaining a copy
of this software and associated documentation files (the "Software"), to deal
in the Software without restriction, including without limitation the rights
to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in
all copies or substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
SOFTWARE.
*/
