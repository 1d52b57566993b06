/* dem.h - discrete elements in 2D and 3D for coaldiff, header-only C99 (and C++).

   Rigid disks (2D) or spheres (3D) joined by breakable bonds, frictional contacts between touching
   disks and between disks and straight rigid walls, a neighbour grid with a
   Verlet skin, and a velocity Verlet integrator with damping; and builders of
   the samples a breaking-coal study starts from: the regular hexagonal
   packing, a disc cut from it, and a random dense packing of polydisperse
   disks. For hosts that need the mechanics of a sample that cracks while gas
   leaves it (coaldiff.h's diffusion, or their own). The caller owns every
   array; nothing is allocated and there are no globals. The 3D half (names
   ending in 3d, see SPHERES IN 3D) has its own system struct and the same
   rules. Not here: periodic boundaries, finite (segment) walls, threads in 3D.

   CONFIGURATION (define before including)
     DEM_REAL   floating type of the caller's arrays (default double). The
                force laws are evaluated in double either way.
     DEM_FN     function attributes (default static inline), e.g. for a CUDA
                or OpenMP host that compiles the same functions for a device
     DEM_NO_DISPATCH  defined: no AVX2 copy of the 2D bond pass's lane loops
                (by default GCC and clang on x86 build one and take it when
                the processor has AVX2; the results are the same bits)

   API, IN THE ORDER A USER CALLS IT
   A sample (counts first, then your arrays, then the build):
     dem_default_hex()                      the paper's 68 x 30 sealed sample, r = 1 m
     dem_hex_counts(&h, &n, &n_links)       disks and links of a hexagonal packing
     dem_hex_build(&h, x, y, row, cap, li, lj, cap_links)   positions and links
     dem_hex_cell_area(r)                   a disk's Voronoi cell, 2 sqrt(3) r^2
     dem_hex_row_spacing(r)                 sqrt(3) r
     dem_hex_width(&h)                      2 r cols
     dem_default_disc()                     a disc of radius 48 m from disks of r = 1 m
     dem_disc_counts(&d, &n, &n_links)      disks and links of the disc
     dem_disc_build(&d, x, y, lost, cap, li, lj, cap_links)   positions, rim, links
     dem_default_pack_spec()                300 disks, radii in [0.5, 1] m, a square box
     dem_pack_work_bytes(n)                 scratch of the random packer
     dem_random_pack(&spec, x, y, r, work, work_bytes, box)   a jammed random packing
     dem_pack3d_work_bytes(n)               scratch of the 3D packer
     dem_random_pack3d(&spec, x, y, z, r, work, work_bytes, box)   a jammed packing of spheres
   The mechanics:
     dem_default_system()                   empty views, prm = dem_default_params()
     dem_default_params()                   the parameters' defaults (listed at its definition)
     dem_disk_inertia(m, r)                 m r^2 / 2
     dem_work_bytes(&s)                     bytes of s.work for the present counts
     dem_check_unbonded(&s, &where)         optional: dem_check before dem_bonds_init
     dem_bonds_init(&s)                     bonds at their present lengths and angles
     dem_check(&s, &where)                  full validation, each fault its own status
     dem_critical_dt(&s, &dt_crit)          the step limit dem_step enforces
     dem_prepare(&s)                        validation, Verlet list, first forces
     dem_step(&s, dt)                       one velocity Verlet step
     dem_get_stats(&s, &stats)              energies, momenta and counters
     dem_bond_state_of(&s, k, &bond)        one bond's forces, stresses and energy
   A sub-domain of a distributed run (SUB-DOMAINS; s.dom, DEM_GHOST disks):
     dem_domain_box(&s, box)                its disks' box, for a max over the ranks into s.dom.box
     dem_step_begin(&s, dt, v)              a step's checks and the DEM_STEP_VALUES maxima to reduce
     dem_rebuild_due(&s, v)                 whether the reduced v rebuild the list (the step to migrate at)
     dem_bond_track(&s, k, track)           bond k's tracked angle, to move with it
     dem_domain_adopt(&s, track)            after migrating disks, bonds and springs, in place of dem_prepare
     dem_step_move(&s, dt, v)               the rebuild if due, the first half kick, the drift
     dem_step_end(&s, dt)                   after the ghosts' refresh: the forces, the second half kick
   Stopping and resuming a run ("saving and restoring a run", at dem_state_bytes):
     dem_state_bytes(&s)                    bytes of what a system carries outside your arrays
     dem_state_save(&s, buf, bytes)         that state (the work block's and the counters)
     dem_state_load(&s, buf, bytes)         restored, in place of dem_prepare
     dem_status_message(status)             the text of a status
   In 3D (spheres; the same order, the same statuses):
     dem_default_lattice3d()                an FCC block of 4 x 4 x 8 cubic cells, r = 1 m
     dem_lattice_counts3d(&L, &n, &n_links) spheres and links of an FCC or HCP block
     dem_lattice_build3d(&L, x, y, z, cap, li, lj, cap_links)   centres and links
     dem_lattice_site_volume3d(r)           volume per sphere, (2r)^3 / sqrt(2)
     dem_default_cylinder3d()               a core of diameter : height 1 : 2 (R = 5 m, H = 20 m)
     dem_core_lattice3d(type, r, &cyl, &L)  the lattice block holding the core, cyl centred on it
     dem_cut_cylinder3d(&cyl, n, x, y, z, nl, li, lj, map, &n, &nl)   the core cut in place
     dem_default_system3d()                 empty views, prm = dem_default_params3d()
     dem_default_params3d()                 the 3D parameters' defaults
     dem_sphere_inertia(m, r)               2 m r^2 / 5
     dem_work_bytes3d(&s)                   bytes of s.work for the present counts
     dem_check_unbonded3d(&s, &where)       optional: dem_check3d before dem_bonds_init3d
     dem_bonds_init3d(&s)                   bonds at their present lengths and orientations
     dem_check3d(&s, &where)                full validation, each fault its own status
     dem_critical_dt3d(&s, &dt_crit)        the step limit dem_step3d enforces
     dem_prepare3d(&s)                      validation, Verlet list, first forces
     dem_step3d(&s, dt)                     one velocity Verlet step
     dem_get_stats3d(&s, &stats)            energies, linear and angular momenta, counters
     dem_bond_state_of3d(&s, k, &bond)      one bond's forces, moments, stresses, energy

   EXAMPLE (a complete program: the paper's bonded sample squeezed between two
   plates for one second; a failed allocation shows as a status)
     #include <stdio.h>
     #include <stdlib.h>
     #include "dem.h"

     #define NEW(n, type) ((type *)calloc((size_t)(n), sizeof(type)))

     int main(void) {
         dem_hex h = dem_default_hex();
         dem_system s = dem_default_system();
         dem_real wpx[2] = {0, 0}, wpy[2] = {0, 0}, wnx[2] = {0, 0}, wny[2] = {1, -1};
         dem_real wvx[2] = {0, 0}, wvy[2] = {0.05, -0.05}, wfx[2], wfy[2];
         dem_real *r, *m, *inertia;
         int n, nl, i, st, *li, *lj;
         long where = -1;
         double dt_crit = 0;
         if ((st = dem_hex_counts(&h, &n, &nl)) != DEM_OK) return 1;
         s.p.n = n; s.b.n = nl; s.w.n = 2; s.c.cap = 4 * n + 64;
         s.p.x = NEW(n, dem_real); s.p.y = NEW(n, dem_real); s.p.vx = NEW(n, dem_real);
         s.p.vy = NEW(n, dem_real); s.p.theta = NEW(n, dem_real); s.p.omega = NEW(n, dem_real);
         s.p.fx = NEW(n, dem_real); s.p.fy = NEW(n, dem_real); s.p.torque = NEW(n, dem_real);
         s.p.radius = r = NEW(n, dem_real); s.p.mass = m = NEW(n, dem_real);
         s.p.inertia = inertia = NEW(n, dem_real);
         s.b.i = li = NEW(nl, int); s.b.j = lj = NEW(nl, int); s.b.rest = NEW(nl, dem_real);
         s.b.ai = NEW(nl, dem_real); s.b.aj = NEW(nl, dem_real); s.b.broken = NEW(nl, unsigned char);
         s.w.px = wpx; s.w.py = wpy; s.w.nx = wnx; s.w.ny = wny; s.w.vx = wvx; s.w.vy = wvy;
         s.w.fx = wfx; s.w.fy = wfy;
         s.c.i = NEW(s.c.cap, int); s.c.j = NEW(s.c.cap, int); s.c.bond = NEW(s.c.cap, int);
         s.c.ut = NEW(s.c.cap, dem_real);
         s.work_bytes = dem_work_bytes(&s);
         s.work = malloc(s.work_bytes);
         if ((st = dem_hex_build(&h, s.p.x, s.p.y, NULL, n, li, lj, nl)) != DEM_OK) return 1;
         for (i = 0; i < n; ++i) {
             r[i] = h.radius; m[i] = 3.14159265358979 * r[i] * r[i];
             inertia[i] = dem_disk_inertia(m[i], r[i]);
             if (s.p.y[i] + r[i] > wpy[1]) wpy[1] = s.p.y[i] + r[i];
         }
         s.prm.bond_kn = 1e4; s.prm.bond_ks = 2e3; s.prm.bond_kb = 2e3;
         s.prm.bond_tensile_strength = 60; s.prm.bond_shear_strength = 70;
         s.prm.contact_kn = 1e4; s.prm.contact_kt = 2.5e3; s.prm.restitution = 0.5;
         s.prm.local_damping = 0.7; s.prm.skin = 0.2;
         if ((st = dem_bonds_init(&s)) == DEM_OK && (st = dem_check(&s, &where)) == DEM_OK &&
             (st = dem_critical_dt(&s, &dt_crit)) == DEM_OK && (st = dem_prepare(&s)) == DEM_OK)
             while (st == DEM_OK && s.t < 1) st = dem_step(&s, 0.15 * dt_crit);
         printf("t = %.3f s, plate force %.4g N, %ld bonds broken: %s (at %ld)\n", s.t,
                (double)wfy[1], s.n_broken_total, dem_status_message(st), where);
         return st != DEM_OK;
     }

   EXAMPLE IN 3D (the default FCC block, 512 spheres, bonded, between the
   floor and a lid that moves down at 0.2 m/s for one second)
     #include <stdio.h>
     #include <stdlib.h>
     #include "dem.h"

     #define NEW(n, type) ((type *)calloc((size_t)(n), sizeof(type)))

     int main(void) {
         dem_lattice3d L = dem_default_lattice3d();
         dem_system3d s = dem_default_system3d();
         dem_real wpx[2] = {0, 0}, wpy[2] = {0, 0}, wpz[2] = {0, 0}, wnx[2] = {0, 0}, wny[2] = {0, 0};
         dem_real wnz[2] = {1, -1}, wvx[2] = {0, 0}, wvy[2] = {0, 0}, wvz[2] = {0, -0.2}, wfx[2], wfy[2], wfz[2];
         dem_real *r, *m, *in;
         int n, nl, i, st, *li, *lj;
         long where = -1;
         double dt_crit = 0;
         if ((st = dem_lattice_counts3d(&L, &n, &nl)) != DEM_OK) return 1;
         s.p.n = n; s.b.n = nl; s.w.n = 2; s.c.cap = 16 * n + 64;
         s.p.x = NEW(n, dem_real); s.p.y = NEW(n, dem_real); s.p.z = NEW(n, dem_real);
         s.p.vx = NEW(n, dem_real); s.p.vy = NEW(n, dem_real); s.p.vz = NEW(n, dem_real);
         s.p.qw = NEW(n, dem_real); s.p.qx = NEW(n, dem_real); s.p.qy = NEW(n, dem_real); s.p.qz = NEW(n, dem_real);
         s.p.wx = NEW(n, dem_real); s.p.wy = NEW(n, dem_real); s.p.wz = NEW(n, dem_real);
         s.p.fx = NEW(n, dem_real); s.p.fy = NEW(n, dem_real); s.p.fz = NEW(n, dem_real);
         s.p.tx = NEW(n, dem_real); s.p.ty = NEW(n, dem_real); s.p.tz = NEW(n, dem_real);
         s.p.radius = r = NEW(n, dem_real); s.p.mass = m = NEW(n, dem_real); s.p.inertia = in = NEW(n, dem_real);
         s.b.i = li = NEW(nl, int); s.b.j = lj = NEW(nl, int); s.b.rest = NEW(nl, dem_real);
         s.b.frame = NEW(DEM_BOND_FRAME3D * nl, dem_real); s.b.broken = NEW(nl, unsigned char);
         s.w.px = wpx; s.w.py = wpy; s.w.pz = wpz; s.w.nx = wnx; s.w.ny = wny; s.w.nz = wnz;
         s.w.vx = wvx; s.w.vy = wvy; s.w.vz = wvz; s.w.fx = wfx; s.w.fy = wfy; s.w.fz = wfz;
         s.c.i = NEW(s.c.cap, int); s.c.j = NEW(s.c.cap, int); s.c.bond = NEW(s.c.cap, int);
         s.c.utx = NEW(s.c.cap, dem_real); s.c.uty = NEW(s.c.cap, dem_real); s.c.utz = NEW(s.c.cap, dem_real);
         s.work_bytes = dem_work_bytes3d(&s);
         s.work = malloc(s.work_bytes);
         if ((st = dem_lattice_build3d(&L, s.p.x, s.p.y, s.p.z, n, li, lj, nl)) != DEM_OK) return 1;
         for (i = 0; i < n; ++i) {
             r[i] = L.radius; m[i] = (dem_real)4.18879 * r[i] * r[i] * r[i]; in[i] = dem_sphere_inertia(m[i], r[i]);
             s.p.qw[i] = 1;
             if (s.p.z[i] + r[i] > wpz[1]) wpz[1] = s.p.z[i] + r[i];
         }
         s.prm.bond_kn = 1e4; s.prm.bond_ks = 2e3; s.prm.bond_kt = 500; s.prm.bond_kb = 500;
         s.prm.bond_tensile_strength = 100; s.prm.bond_shear_strength = 150;
         s.prm.contact_kn = 1e4; s.prm.contact_kt = 2.5e3; s.prm.restitution = 0.5;
         s.prm.local_damping = 0.7; s.prm.skin = 0.2;
         if ((st = dem_bonds_init3d(&s)) == DEM_OK && (st = dem_check3d(&s, &where)) == DEM_OK &&
             (st = dem_critical_dt3d(&s, &dt_crit)) == DEM_OK && (st = dem_prepare3d(&s)) == DEM_OK)
             while (st == DEM_OK && s.t < 1) st = dem_step3d(&s, 0.15 * dt_crit);
         printf("t = %.3f s, lid force %.4g N, %ld bonds broken: %s (at %ld)\n", s.t, (double)wfz[1],
                s.n_broken_total, dem_status_message(st), where);
         return st != DEM_OK;
     }

   UNITS
   SI throughout. A disk is a cylinder of unit thickness (1 m) seen end-on:
   mass kg, force N, torque N m, stiffness N/m, stress Pa on a section of the
   given width and unit thickness. A uniform disk has I = m r^2 / 2
   (dem_disk_inertia).

   DISKS (dem_particles, struct-of-arrays views on the caller's arrays)
   x, y, vx, vy, theta, omega, force and torque accumulators fx, fy, torque,
   radius, mass, inertia, optional external forces and torques (fx_ext,
   fy_ext, torque_ext: a host's fluid drag, held over the step) and a flag:
   DEM_FREE disks move under their forces; DEM_FIXED disks move at their own
   (vx, vy, omega), which forces never change (zero: held in place; else a
   prescribed boundary row); DEM_GHOST disks are another rank's (SUB-DOMAINS).

   BONDS (dem_bonds): a rotational bond in the manner of Esys-Particle's
   (Wang et al. 2006: normal, shear and bending springs), in 2D, written here
   in a total, potential form. Chosen over Potyondy and Cundall's parallel
   bond because its three springs are given directly as spring constants
   (kn, ks, kb), so the lattice's elastic constants follow from them in closed
   form (below), and because in total (not incremental) form it derives from
   a potential: bonded motion without damping conserves energy (no drift,
   only velocity Verlet's bounded O(dt^2) oscillation) and angular momentum to
   round-off, which the tests check. For a bond i-j with unit vector n
   (i -> j), distance d, angle phi, tangent t = (-n_y, n_x), and the rotation
   of each disk relative to the bond line alpha = theta - phi - a0 (a0
   recorded by dem_bonds_init, wrapped to [-pi, pi)):
       U = kn (d - d0)^2 / 2 + ks s^2 / 2 + kb b^2 / 2,
       s = r_i alpha_i + r_j alpha_j  (shear displacement at the bond),
       b = alpha_j - alpha_i          (relative rotation, bending),
   so that tension F_n = kn (d - d0), shear force F_s = ks s (r_i + r_j) / d
   (on j along t), torques -ks s r_i + kb b on i and -ks s r_j - kb b on j.
   Strength, on the bond's section of half-width R_b = lambda min(r_i, r_j)
   (area A = 2 R_b, second moment I = 2 R_b^3 / 3, unit thickness), as in
   Potyondy and Cundall's beam criterion:
       tensile  sigma = F_n / A + |M| R_b / I  >= bond_tensile_strength, M = kb b
       shear    tau   = |F_s| / A              >= bond_shear_strength
   break the bond (checked on every force evaluation, before its force is
   applied; an optional per-bond factor b.strength[k] scales both strengths,
   for samples with a spread of strengths); b.broken[k] = 1 stays set, and a
   broken pair interacts as two unbonded disks (contact only). s.n_broken
   counts the bonds broken in the last step, s.broken_list (optional,
   capacity broken_cap) lists them.
   Elastic constants of the bonded triangular lattice (nearest-neighbour
   bonds, spacing d, cell area sqrt(3) d^2 / 2, uniform strain, no net
   rotation): the energy density gives the 2D Lame constants
   lambda = sqrt(3) (kn - ks) / 4, mu = sqrt(3) (kn + ks) / 4, hence
       E  = 2 sqrt(3) kn (kn + ks) / (3 kn + ks)   (N/m: force per length)
       nu = (kn - ks) / (3 kn + ks)
   (central springs, ks = 0: E = 2 kn / sqrt(3), nu = 1/3; kb plays no part).

   CONTACTS (dem_contacts, the Verlet list and its history)
   Touching unbonded disks (overlap delta = r_i + r_j - d > 0) and disks
   touching a wall (delta = r_i - (x - p) . n_wall > 0), one law for both
   (m_eff = m_i m_j / (m_i + m_j) between disks, m_i against a wall):
       normal      F_n = max(0, kn delta - c v_n),  c = 2 zeta sqrt(m_eff kn),
                   zeta = -ln e / sqrt(pi^2 + ln^2 e) (e: restitution; e = 1
                   no dashpot). The force is cut at zero (no pull as the disks
                   part), so the rebound is above e: e = 0.5 rebounds at 0.55,
                   and as e -> 0 it tends to e^-2 = 0.135, the critically
                   damped limit (tests/test_extremes_mech.c)
       tangential  u_t += v_t dt (v_t the sliding velocity of the contact
                   points, rotation included), F_t = -kt u_t, and when
                   |F_t| > mu F_n the spring is cut back to |F_t| = mu F_n
                   (Coulomb slip). u_t is kept per pair in the list, carried
                   across rebuilds, and reset when the pair separates.
   The list holds every pair within r_i + r_j + skin (bonded pairs included,
   skipped while their bond is intact) and every disk within r_i + skin of a
   wall; it is rebuilt (an O(n) cell grid, cells at least 2 r_max + skin wide,
   at most 2n + 16 of them) when some disk or wall would end a step more than
   skin / 2 from its place at the last rebuild, so no contact is ever missed.
   A full list returns DEM_ERR_CAPACITY before anything moves. Contact forces
   are equal and opposite (linear momentum is conserved); the tangential force
   acts at each disk's surface along n, so with overlap its torques do not
   balance exactly (angular momentum changes by O(overlap / r)), as in most
   DEM codes. Bonds conserve both.

   WALLS (dem_walls): straight lines through (px, py) with unit normal
   (nx, ny) pointing to the disks' side. DEM_WALL_VELOCITY walls move at
   (vx, vy); DEM_WALL_FORCE walls (mass, fext_x, fext_y) are integrated like
   disks. After each step w.fx, w.fy hold the force the disks exert on each
   wall (for stress-strain curves: stress = -w.fy / width).

   INTEGRATOR (dem_step): velocity Verlet,
       v += dt/2 F/m;  x += dt v;  F = F(x, v);  v += dt/2 F/m
   (theta, omega, torque and I likewise), second order and symplectic for the
   conservative part (bonds, contact springs); the velocity-dependent forces
   (dashpot, friction increment, damping) see the half-step velocity.
   Damping of free disks, both optional: local (Cundall) F -= alpha |F| sign(v)
   per component, and viscous F -= gamma m v (torque -= gamma I omega).
   What a step pays for is what the scene uses: with prm.rotation = 0 no
   torque is summed and theta, omega are not integrated; central bonds
   (bond_ks = bond_kb = 0) skip the bond angles (tracked from step to step
   without atan2 in double builds, see dem__bond_angles_tracked); friction 0
   or contact_kt = 0 skips the tangential springs; infinite strengths skip
   the breaking test; restitution 1 skips the dashpot.

   THE CRITICAL STEP (dem_critical_dt, enforced by dem_step)
       dt_crit = min_i min( sqrt(m_i / k), sqrt(I_i / (k r_i^2 + kb)) ),
       k = max(contact_kn, contact_kt, bond_kn, bond_ks),
   the period / (2 pi) of a disk on its stiffest spring, in translation and in
   rotation (infinite when nothing is stiff). Velocity Verlet on one spring to
   a fixed point is unstable above 2 dt_crit, on a free pair above
   sqrt(2) dt_crit, on a disk held by Z springs above 2 / sqrt(2 Z k / m)
   (0.58 dt_crit for Z = 6): above dt_crit no bonded sample is stable, so
   dem_step refuses such a dt with DEM_ERR_UNSTABLE (nothing changed) unless
   prm.allow_large_dt = 1 (stability studies; the blow-up checks still run).
   A limit that underflows to 0 (a mass far below the stiffness, 5e-324
   against k = 1e4) is DEM_ERR_NO_STABLE_STEP from dem_critical_dt and from
   dem_step.
   Take dt = 0.1 .. 0.2 dt_crit. A step that would move a disk or wall more
   than skin / 2 is refused (DEM_ERR_BLOW_UP, nothing changed); after a step,
   a non-finite position, velocity or force gives DEM_ERR_NON_FINITE and an
   overlap beyond the smaller radius DEM_ERR_BLOW_UP (the state is then kept
   for inspection, not rolled back: a copy of the whole state on every step
   would add about a third to the memory a step moves): a run that blows up
   never goes on under DEM_OK.

   SUB-DOMAINS (a distributed run: the header holds no MPI, the host sends)
   A rank's system holds the disks it owns and, flagged DEM_GHOST, read-only
   copies of the disks other ranks own that come within reach of its own (a
   halo wider than r_i + r_j + skin); its disks in one global order (a
   global id each, ascending), its bonds every bond whose two disks it holds,
   in the global bond order; s.dom.n_total the whole sample's disk count and
   s.dom.box the whole sample's box (dem_domain_box on each rank, a max over
   the ranks, before dem_prepare). A step is three calls with the host's
   exchanges between them:
       dem_step_begin(&s, dt, v)   v: DEM_STEP_VALUES maxima over the owned disks
       (max of v over the ranks, element by element)
       dem_step_move(&s, dt, v)    rebuild when due (the same step on every rank), kick, drift
       (each ghost's x, y, theta, vx, vy, omega from its owner)
       dem_step_end(&s, dt)        forces, second half kick
   Then every owned disk evolves as in a run of the whole sample to the bit,
   on any number of ranks: its force is the same sum in the same order. Why:
   body force, then its bonds in bond order (each bond evaluated from the
   same numbers: both ends are exact copies), then its contacts in the order
   of the list, which is grouped by first disk in global order and, within a
   disk, follows the neighbour grid's cells; the grid is the whole sample's
   (from s.dom.box and s.dom.n_total, a window of it per rank) and is
   rebuilt at the same steps (the reduced maxima decide), so each rank's list
   is the whole sample's restricted to the pairs it holds. A bond between an
   owned disk and a ghost is evaluated on both ranks and breaks on both in
   the same step; a host books each break once (e.g. on the rank owning the
   bond's first disk). Ghosts are never kicked or damped (their drift is
   overwritten by the refresh), leave the rebuild test and the walls' forces
   to their owners: the walls' forces summed over the ranks are the whole
   sample's (exactly so when each wall touches one rank's disks; force-driven
   walls need that sum inside the step and are not supported in
   sub-domains). Forces on ghosts, n_touching, n_broken and dem_get_stats
   count what the rank holds, ghosts included.
   MIGRATION: a disk may change rank at a step whose rebuild is due
   (dem_rebuild_due on the reduced v, between dem_step_begin and
   dem_step_move): the host rebuilds each rank's arrays with every disk's
   full state (forces and torques included), every bond's rest, ai, aj,
   broken, strength and its dem_bond_track, the contact list's tangential
   springs of the pairs now held (new indices, grouped by first disk, bond
   -1), a work block for the new counts, and calls dem_domain_adopt, which
   evaluates nothing; dem_step_move then rebuilds the list. Take a disk's
   state from its owner and a bond's track or a pair's spring from the rank
   owning its first disk (tests/test_dem_domain.c in one process,
   examples/mpi_crush.c over MPI). On one system (no ghosts, s.dom zero) the
   three calls are dem_step to the bit.

   WORK MEMORY AND CHECKS
   s.work is one block of dem_work_bytes(&s) bytes (aligned to a double),
   sized from s.p.n, s.b.n, s.w.n and s.c.cap: the neighbour grid, the list
   under construction, and the state a run carries from step to step (where
   each disk was at the last rebuild, each bond's tracked angle). Keep it
   attached for the run (a copy of a system copies its block too;
   dem_state_save and dem_state_load carry its state across a stop of the
   program, with the counters). A missing
   or short block is DEM_ERR_WORK_SIZE before anything is written. dem_check
   is the full validation (one status per fault, *where the offending disk,
   bond or wall, -1 when the fault is not at an index); dem_prepare runs it
   too. dem_step checks in O(1) what may change between steps (parameters,
   counts, dt; a changed stiffness costs one pass to renew dt_crit) and,
   where it indexes, the indices it is about to use; call
   dem_prepare again after changing a count, a position by hand, a radius,
   mass or inertia, a bond or a wall.

   THE HEXAGONAL PACKING (dem_hex)
   Rows k = 0 .. rows-1 from the bottom, centres at y = r + k sqrt(3) r.
     sealed sides (periodic_x = 0): even rows hold cols disks at x = r + 2 r i,
       odd rows cols-1 disks at x = 2r + 2 r i, so both sides are flush with
       x = 0 and x = 2 r cols. The paper's sample is rows = 68, cols = 30:
       2006 disks and 5824 links.
       links = sum over rows of (n_row - 1) + (rows - 1) 2 (cols - 1).
     periodic sides (periodic_x = 1): every row holds cols disks, even rows at
       x = r + 2 r i, odd rows at x = 2 r i, period 2 r cols; the last disk of a
       row is linked to the first. Needs cols >= 3 (else links repeat).
       links = rows cols + (rows - 1) 2 cols.
   Disks are numbered row by row, left to right; every link has i < j except
   the periodic wrap links, and links are listed in increasing i.
   The Voronoi cell of a disk in the packing has area (sqrt(3)/2)(2r)^2
   (dem_hex_cell_area), the measure coaldiff.h divides amounts by.

   THE DISC (dem_disc)
   A circular sample of radius R cut from the sealed hexagonal packing of
   disks of radius r, centred on a disk: from the block of
   rows = 2 floor(R / (sqrt(3) r)) + 5 and cols = floor(R / r) + 4, the disk
   of the middle row nearest the block's middle (the left one of a tie) is
   the centre, and every disk whose centre is within R (1 + 5e-13) of it is
   kept, with the links among them, in the hexagonal packing's order.
   Positions are relative to the centre disk. The rim is the disks that lost
   a neighbour in the cut: lost[i] = 6 - the kept neighbours of disk i.

   THE RANDOM DENSE PACKING (dem_random_pack)
   Random sequential insertion, then DEM compression with this header's own
   integrator: n disks with radii uniform in [r_min, r_max] are dropped at
   random, without overlap, into a box of packing fraction 0.25 (far below
   the 0.547 at which insertion jams, so it always succeeds); four
   frictionless walls then close in, servo-controlled: at 0.01 r_mean per
   time unit sqrt(m_mean / kn) while the mean wall pressure P is low, at
   (1 - P / P*) of that speed as it nears the target P* = 1e-3 kn (overlaps
   ~1e-3 r), backing off above it, the speed following that law with a lag
   of ten steps; local damping 0.3. It stops when P is
   within 5% of P* and the kinetic energy is below 1e-10 n kn r_mean^2. The
   result is a jammed, frictionless, isotropic packing (area fraction near
   0.84, the 2D random close packing), overlapping by about 1e-3 r_mean.
   Deterministic for a given seed (SplitMix64, no global state). The
   insertion is O(n^2) (brute-force overlap tests), the compression O(n) per
   step over O(sqrt(n)) steps' worth of wall travel: meant for samples of up
   to some thousands of disks. The disks' density (1 kg/m^3), stiffness and
   damping inside are the packer's own. Then bond touching pairs yourself
   (e.g. gap below 1e-2 r) and call dem_bonds_init.

   SPHERES IN 3D (dem_system3d: dem_spheres3d, dem_bonds3d, dem_walls3d,
   dem_contacts3d, dem_params3d)
   Every 3D name is its 2D counterpart's with 3d at the end, as
   dem_random_pack3d: one prefix for the header, and a 2D host moving to 3D
   appends 3d to the calls it knows. A sphere: centre, velocity, orientation
   (a unit quaternion qw, qx, qy, qz, body to world), angular velocity
   (wx, wy, wz, world frame), force and torque, radius, mass, inertia (a
   solid sphere 2 m r^2 / 5: dem_sphere_inertia), optional flag and external
   force and torque (fx_ext .. fz_ext, tx_ext .. tz_ext: a host's fluid drag,
   held over the step). A quaternion, not a rotation vector: composing two rotations is one
   product with no singularity at any angle (a rotation vector's map is
   singular at 2 pi and needs trigonometry per composition), and the drift
   of round-off off the unit sphere is undone by dividing by the norm.
   Statuses, work block, checks (dem_check3d: |q|^2 within 1e-6 of 1, else
   DEM_ERR_BAD_STATE), read-back and the refusal of non-finite results are
   the 2D ones. No threads in 3D (one core; bit-identical everywhere).

   BONDS IN 3D: Esys-Particle's rotational bond (Wang, Abe, Latham and Mora
   2006: normal, shear, twisting and bending springs), written in a total
   form from the spheres' positions and orientations, not incrementally:
   like the 2D bond it then derives from a potential, so undamped bonded
   motion conserves energy (velocity Verlet's bounded O(dt^2) oscillation,
   no drift) and angular momentum to round-off, and it is objective by
   construction (a rigid rotation of a bonded pair, however large, loads
   nothing; an incremental law accumulates rotation errors and needs its
   springs rotated step by step). dem_bonds_init3d records for bond k the
   rest length d0, the bond direction in each sphere's body frame (u_i, u_j;
   in the world b_i = q_i u_i conj(q_i), b_i = n and b_j = -n at bonding)
   and c0 = conj(q_j) q_i. With n the unit vector i -> j, d the distance,
   P = I - n n^T, the relative rotation p = q_j c0 conj(q_i) (the identity
   at bonding; its vector part p_v = sin(phi / 2) a for a turn phi about a):
       U = kn (d - d0)^2 / 2 + ks |s|^2 / 2 + kt tw^2 / 2 + kb |be|^2 / 2,
       s  = P (r_j b_j - r_i b_i)  (shear: the sideways offset of the two
                                    material points that met at the bond)
       tw = 2 p_v . n              (twist, ~ the turn about the bond axis)
       be = 2 P p_v                (bending, ~ the turn about axes across it)
   and the forces and torques are its exact derivatives (a turn d theta of
   sphere j changes q_j by (0, d theta / 2) q_j): with
   g = dU/dp_v = 4 kb p_v + 4 (kt - kb) (p_v . n) n and
   G = dU/dn = -ks (w . n) w + 4 (kt - kb) (p_v . n) p_v, w = r_j b_j - r_i b_i,
       force on j = -kn (d - d0) n - P G / d (on i the opposite),
       torque on j = r_j ks s x b_j - (p_w g + p_v x g) / 2,
       torque on i = -r_i ks s x b_i + (p_w g - p_v x g) / 2.
   For touching spheres the shear spring is ks against a sideways offset of
   j, and the moments are kt tw and kb |be|, as in Wang et al. Strength, on
   the parallel bond's section of radius R_b = lambda min(r_i, r_j)
   (A = pi R_b^2, I = pi R_b^4 / 4, J = 2 I), Potyondy and Cundall's
   criterion with its moment terms:
       tensile  sigma = F_n / A + M_b R_b / I >= bond_tensile_strength,
       shear    tau   = |F_s| / A + M_t R_b / J >= bond_shear_strength,
   F_n = kn (d - d0), F_s the force's part across n, M_t = kt |tw|,
   M_b = kb |be|; checked at every force evaluation before the force is
   applied, b.strength[k] scaling both, as in 2D.
   Elastic constants of the bonded FCC lattice (nearest neighbours d0 apart,
   volume d0^3 / sqrt(2) per sphere; a uniform strain turns no sphere and
   moves every sphere affinely, FCC being a Bravais lattice with inversion
   symmetry; kt, kb play no part):
       C11 = sqrt(2) (kn + ks) / d0,  C12 = (kn - ks) / (sqrt(2) d0),
       C44 = (kn + ks) / (sqrt(2) d0),
   so along <100> E = (C11 - C12)(C11 + 2 C12) / (C11 + C12) and
   nu = C12 / (C11 + C12) = (kn - ks) / (3 kn + ks); central springs
   (ks = 0) give the Cauchy relation C12 = C44 = C11 / 2.

   CONTACTS AND WALLS IN 3D: the 2D law with vectors. Between unbonded
   spheres (n from i to j, overlap r_i + r_j - d) and between a sphere and
   a plane wall (n the wall's normal, overlap r - (x - p) . n): the normal
   spring and dashpot, cut at zero; a tangential spring u_t (3 reals per
   list entry) that is first turned into the present contact plane with its
   length kept (its part along n removed, the rest rescaled), then advanced
   by the sliding velocity at the contact point (v_j - a_j w_j x n -
   v_i - a_i w_i x n) times dt, F_t = -kt u_t, cut back to |F_t| = mu F_n when
   it slips. Torques -a n x F_t on each sphere, with the lever a = r - ov/2
   for a pair (one contact point halfway through the overlap, so friction
   keeps the pair's angular momentum) and a = r at a wall. Plane walls (point p, unit
   normal into the spheres' side) move at their velocity or, force-driven,
   are integrated from their mass, applied force and the spheres' force on
   them; w.fx, w.fy, w.fz read back the force the spheres exert on each wall.
   Local (per component of force and torque) and viscous damping as in 2D.
   THE 3D NEIGHBOUR GRID: a cell list over the spheres' bounding box, cells
   at least 2 r_max + skin wide and at most 2 n + 16 of them (wider cells
   when the box is sparse), a counting sort by cell, each sphere's 27
   cells searched; the Verlet list holds every pair within r_i + r_j + skin
   and every sphere within r + skin of a wall, with the contact history
   carried across rebuilds, and is rebuilt when some sphere or wall would
   end a step more than skin / 2 from its place at the last rebuild.

   THE 3D INTEGRATOR (dem_step3d): velocity Verlet with each sphere rotated
   as a rigid body,
       v += dt/2 F/m,  w += dt/2 T/I;  x += dt v,  q <- exp(dt w / 2) q;
       F, T at the new state;  v += dt/2 F/m,  w += dt/2 T/I,
   exp(dt w / 2) = (cos(|w| dt / 2), sin(|w| dt / 2) w / |w|), then q
   renormalised. A sphere's inertia is isotropic, so L = I w has no
   gyroscopic term and the drift at constant w is this rotation exactly: the
   scheme is the symmetric (Strang) splitting of kinetic and potential flows,
   second order and symplectic; the energy error is O(dt^2) and bounded,
   linear and angular momentum are conserved to round-off by the bonds
   (tests/test_dem3d.c measures both). The critical step:
       dt_crit = min_i min(sqrt(m_i / k), sqrt(I_i / (k r_i^2 + kr))),
   k = max(contact_kn, contact_kt, bond_kn, bond_ks), kr = max(bond_kt,
   bond_kb), enforced as in 2D.

   THE 3D LATTICES (dem_lattice3d): a block of nx x ny x nz unit cells of 4
   spheres of radius r, nearest neighbours d = 2 r apart, every touching
   pair linked (12 per interior sphere), the block in x, y, z >= 0 with its
   first sphere at (r, r, r). FCC: the cubic cell, edge sqrt(2) d, basis
   (0,0,0), (1/2,1/2,0), (1/2,0,1/2), (0,1/2,1/2). HCP (ABAB stacking along
   z): the orthohexagonal cell d x sqrt(3) d x 2 sqrt(2/3) d, basis (0,0,0),
   (1/2,1/2,0), (1/2,1/6,1/2), (0,2/3,1/2). Spheres numbered cell by cell
   (x fastest), 4 per cell; links i < j in increasing i, found by a distance
   test among the 27 cells around each sphere's own (O(n)). Volume per
   sphere d^3 / sqrt(2) in both (dem_lattice_site_volume3d). For a random
   packing in a box use dem_random_pack3d, then bond the touching pairs.
   THE CORE (dem_cylinder3d): a cylinder along z (axis cx, cy, radius,
   centres in z0 .. z1) cut in place from any packing by dem_cut_cylinder3d
   (kept spheres to the front in their order, links among them renumbered,
   map[old] = new index or -1 for the caller's own arrays);
   dem_core_lattice3d sizes the lattice block for a core and centres the
   cylinder on it (the laboratory core, diameter : height = 1 : 2, is
   dem_default_cylinder3d's shape).

   THREADS AND SPEED
   Built with OpenMP (-fopenmp; nothing changes without it), a step's
   passes over the disks, bonds and contacts and the list rebuild run on
   threads once a pass has 4096 items: owner computes, each bond and contact
   evaluated into its own result, breaks settled in bond order on one
   thread, each disk summing its bonds and then its contacts in the order of
   the serial passes, so the results are the serial build's to the bit on
   any number of threads (tests/test_threads.sh). Where other jobs share the
   cores, set OMP_WAIT_POLICY=passive. In double builds the bonds are taken
   in blocks of 64 through loops the compiler vectorises (SSE2 at the
   default -O2; with GCC or clang on x86 also an AVX2 copy, taken when the
   processor has AVX2: see DEM_NO_DISPATCH), with the results of a
   bond-by-bond loop. Arrays: the step
   reads a dozen disk arrays at the same index together; arrays of more than
   about 128 KiB each from their own malloc start at the same offset within
   a page, and then share one L1 cache set and alias each other's stores
   (twice the step time at 20,000 disks): place them at different offsets
   within a page (bench/bench_sample.h's bs__alloc shows one way).

   LICENCE: MIT, full text at the end of this file.
*/
#ifndef DEM_H
#define DEM_H

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
/* SSE2 (every x86-64) takes two square roots at once in the bond pass */
#if defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2)
#include <emmintrin.h>
#define DEM__SSE2 1
#else
#define DEM__SSE2 0
#endif

/* x86 with GCC or clang: the bond pass's lane loops also in an AVX2 copy, taken
   when the processor has AVX2 (the same operations, so the same bits: no FMA);
   not needed when the whole unit is built for AVX2, and off with DEM_NO_DISPATCH */
#if !defined(DEM_NO_DISPATCH) && !defined(__AVX2__) && DEM__SSE2 && (defined(__GNUC__) || defined(__clang__)) && \
    (defined(__x86_64__) || defined(__i386__))
#define DEM__AVX2 1
#else
#define DEM__AVX2 0
#endif

#ifndef DEM_REAL
#define DEM_REAL double
#endif
#ifndef DEM_FN
#define DEM_FN static inline
#endif
#if defined(__cplusplus)
#define DEM__RESTRICT __restrict
#else
#define DEM__RESTRICT restrict
#endif
/* OpenMP (-fopenmp) runs the passes of a step and the rebuild on threads;
   without it the pragmas are not there at all (no unknown-pragma warning) */
#if defined(_OPENMP)
#define DEM__THREADS 1
#define DEM__OMP(...) _Pragma(#__VA_ARGS__)
#else
#define DEM__THREADS 0
#define DEM__OMP(...)
#endif

typedef DEM_REAL dem_real;

/* ==== statuses ============================================================= */

#define DEM__STATUS_LIST(X)                                                          \
    X(DEM_OK, 0, "ok")                                                                \
    X(DEM_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, negative count, too few rows or columns, a radius not positive and finite, a sample whose extent is not finite in dem_real, a work block not aligned to a double)") \
    X(DEM_ERR_CAPACITY, -2, "a caller buffer is too small (sample arrays or contact list: nothing was changed; broken-bond list: the step was taken, all breaks counted)") \
    X(DEM_ERR_TOO_LARGE, -3, "the sample has more particles or links than an int can count (or the random packer's contact list would)") \
    X(DEM_ERR_NON_FINITE, -4, "a position, velocity or force became NaN or infinite in this step (the state is kept for inspection)") \
    X(DEM_ERR_BLOW_UP, -5, "an overlap exceeded a radius, or a particle or wall would move more than half the skin in one step (time step too large)") \
    X(DEM_ERR_BAD_PARTICLE, -6, "a particle radius, mass or moment of inertia is not positive and finite, or its flag is unknown") \
    X(DEM_ERR_BAD_STATE, -7, "a particle position, angle, velocity, angular velocity or external force is not finite, or two positions are so far apart that their distance overflows") \
    X(DEM_ERR_BAD_BOND, -8, "a bond index is out of range, a bond joins a particle to itself or the same pair as another bond, its rest length is not positive and finite, or its strength factor is not positive and finite") \
    X(DEM_ERR_BAD_WALL, -9, "a wall normal is not of unit length, its drive mode is unknown, a force-driven wall has no positive mass, or a wall value is not finite") \
    X(DEM_ERR_BAD_PARAMS, -10, "a parameter is out of range (negative or non-finite stiffness, friction or damping; restitution outside (0,1]; local damping outside [0,1); strength not positive; skin not positive; rotation or allow_large_dt not 0 or 1)") \
    X(DEM_ERR_BAD_STEP, -11, "the time step is not positive and finite") \
    X(DEM_ERR_WORK_SIZE, -12, "work block missing or shorter than dem_work_bytes() says") \
    X(DEM_ERR_NOT_PREPARED, -13, "dem_prepare has not succeeded since a count (p.n, b.n, w.n, c.cap) changed, or the contact list was changed by hand: call dem_prepare") \
    X(DEM_ERR_UNSTABLE, -14, "the time step is above dem_critical_dt(), where velocity Verlet is unstable; nothing was changed (prm.allow_large_dt = 1 takes it anyway)") \
    X(DEM_ERR_NO_STABLE_STEP, -15, "the critical time step underflows to 0 in double: a mass or moment of inertia is too small for the stiffness (m / k or I / (k r^2 + kb) underflows); nothing was changed (prm.allow_large_dt = 1 steps anyway)")

enum {
#define DEM__ENUM(name, value, text) name = value,
    DEM__STATUS_LIST(DEM__ENUM)
#undef DEM__ENUM
};

/* particle flags */
enum { DEM_FREE = 0, DEM_FIXED = 1, DEM_GHOST = 2 };
/* wall drive modes */
enum { DEM_WALL_VELOCITY = 0, DEM_WALL_FORCE = 1 };

#define DEM__PI 3.14159265358979323846
#define DEM__TWO_PI 6.28318530717958647692
#define DEM__SQRT3 1.7320508075688772
/* bonds evaluated together by the bond pass of a step */
#define DEM__BOND_BLOCK 64
/* a pass runs on threads only from this many items on (below, starting the
   team costs more than it saves) */
#define DEM__OMP_MIN 4096
/* every sub-array of a work block starts at a multiple of this many bytes */
#define DEM__LINE 64
/* the alignment a work block's address must have */
#define DEM__ALIGN (sizeof(dem_real) > sizeof(double) ? sizeof(dem_real) : sizeof(double))
/* double builds track each bond's angle from step to step instead of calling
   atan2; in float an accumulated angle would drift, so float builds keep atan2 */
#define DEM__TRACK_ANGLES (sizeof(dem_real) >= sizeof(double))

/* ==== types ================================================================ */

/* The regular hexagonal packing (see THE HEXAGONAL PACKING above). */
typedef struct dem_hex {
    int rows;          /* number of rows, >= 1 */
    int cols;          /* disks in the even rows (and in every row when periodic) */
    dem_real radius;   /* disk radius r > 0, m */
    int periodic_x;    /* 0: sealed, flush sides; 1: periodic in x */
} dem_hex;

/* A disc cut from the sealed hexagonal packing (see THE DISC above). */
typedef struct dem_disc {
    double radius;          /* R > 0, m: disks whose centre is within R of the centre disk's are kept */
    dem_real disk_radius;   /* r > 0, m: the radius of the packing's disks */
} dem_disc;

/* The random dense packing (see THE RANDOM DENSE PACKING above). */
typedef struct dem_pack_spec {
    int n;                  /* disks, 1 .. (INT_MAX - 64) / 6 */
    double r_min, r_max;    /* radius range, 0 < r_min <= r_max, m */
    double aspect;          /* width / height of the box, > 0 */
    unsigned long long seed;
} dem_pack_spec;

typedef struct dem_particles {
    int n;                            /* number of disks */
    dem_real *x, *y;                  /* centre, m */
    dem_real *vx, *vy;                /* velocity, m/s */
    dem_real *theta, *omega;          /* rotation angle, rad; angular velocity, rad/s */
    dem_real *fx, *fy, *torque;       /* force (N) and torque (N m) of the last evaluation */
    const dem_real *radius;           /* m, > 0 */
    const dem_real *mass;             /* kg, > 0 (used in contacts even when fixed) */
    const dem_real *inertia;          /* kg m^2, > 0; a uniform disk has m r^2 / 2 */
    const unsigned char *flag;        /* DEM_FREE / DEM_FIXED / DEM_GHOST (SUB-DOMAINS); NULL: all free */
    const dem_real *fx_ext, *fy_ext;  /* optional external force (N) per disk, e.g. a fluid's
                                         drag; added at every force evaluation; NULL: none */
    const dem_real *torque_ext;       /* optional external torque (N m); NULL: none */
} dem_particles;

typedef struct dem_bonds {
    int n;                            /* number of bonds */
    const int *i, *j;                 /* the two disks of each bond */
    dem_real *rest;                   /* rest length d0, m       (dem_bonds_init) */
    dem_real *ai, *aj;                /* theta - phi at bonding  (dem_bonds_init) */
    unsigned char *broken;            /* 0 intact, 1 broken; never set back by dem.h */
    const dem_real *strength;         /* per-bond factor on both strengths (> 0); NULL: all 1 */
} dem_bonds;

typedef struct dem_walls {
    int n;                            /* number of walls */
    dem_real *px, *py;                /* a point of the line, m (moves with the wall) */
    const dem_real *nx, *ny;          /* unit normal pointing into the particles' side */
    dem_real *vx, *vy;                /* velocity, m/s (given, or integrated when force-driven) */
    const unsigned char *mode;        /* DEM_WALL_VELOCITY / DEM_WALL_FORCE; NULL: all velocity */
    const dem_real *mass;             /* kg, force-driven walls only */
    const dem_real *fext_x, *fext_y;  /* applied force, N, force-driven walls only */
    dem_real *fx, *fy;                /* read back: force the particles exert on the wall, N */
} dem_walls;

/* The Verlet list: every disk pair closer than r_i + r_j + skin and every
   disk-wall pair closer than r_i + skin at the last rebuild, with the contact
   history. j >= 0 is a disk (i < j); j < 0 is wall -1 - j. Written by dem.h
   only (the caller provides the arrays and cap). */
typedef struct dem_contacts {
    int n, cap;                       /* entries in use, capacity of the arrays */
    int *i, *j;                       /* the pair */
    int *bond;                        /* index of the bond joining the pair, or -1 */
    dem_real *ut;                     /* tangential spring displacement, m (0 when apart) */
} dem_contacts;

typedef struct dem_params {
    double contact_kn;       /* normal contact spring, N/m (force = kn overlap) */
    double contact_kt;       /* tangential contact spring, N/m */
    double restitution;      /* normal coefficient of restitution e in (0, 1]: a dashpot
                                c = 2 zeta sqrt(m_eff kn), zeta = -ln e / sqrt(pi^2 + ln^2 e) */
    double friction;         /* Coulomb coefficient between disks, >= 0 */
    double wall_friction;    /* Coulomb coefficient between disks and walls, >= 0 */
    double bond_kn;          /* bond normal spring, N/m */
    double bond_ks;          /* bond shear spring, N/m */
    double bond_kb;          /* bond bending spring, N m/rad */
    double bond_lambda;      /* bond half-width R_b = lambda min(r_i, r_j), dimensionless */
    double bond_tensile_strength; /* Pa (per unit thickness: N/m^2); HUGE_VAL: never */
    double bond_shear_strength;   /* Pa; HUGE_VAL: never */
    double local_damping;    /* Cundall's alpha in [0, 1): F -= alpha |F| sign(v) per component */
    double viscous_damping;  /* gamma, 1/s: F -= gamma m v, torque -= gamma I omega */
    double gravity_x, gravity_y; /* body acceleration, m/s^2 */
    double skin;             /* Verlet skin, m, > 0 */
    int rotation;            /* 1: disks rotate (torques, theta, omega); 0: they only
                                translate: no torque is summed, theta and omega stay as
                                they are and contacts ignore omega (a step pays nothing
                                for rotation) */
    int allow_large_dt;      /* 0: dem_step refuses a dt above dem_critical_dt
                                (DEM_ERR_UNSTABLE); 1: takes it (stability studies) */
} dem_params;

/* A sub-domain of a distributed run (see SUB-DOMAINS): all zero (as
   dem_default_system leaves it) for a system that is the whole sample. */
#define DEM_STEP_VALUES 8     /* the values dem_step_begin gives for a reduction (max) over the ranks */
typedef struct dem_domain {
    long n_total;             /* disks over all ranks, each counted once; 0: not a sub-domain */
    double box[5];            /* -x_min, x_max, -y_min, y_max, r_max over all ranks' disks: the
                                 neighbour grid's frame (dem_domain_box and a max over the ranks
                                 before dem_prepare; dem_step_move keeps it up to date) */
} dem_domain;

/* What dem_prepare records for dem_step: not for the caller to set (copy it
   with the rest of the struct when cloning a prepared system). */
typedef struct dem__prepared {
    int done;                 /* dem_prepare succeeded with these counts */
    int moved, moved_bad;     /* dem_step_move done (and found a position not finite), dem_step_end due */
    double moved_dt;          /* the dt of that dem_step_move */
    int must_rebuild;         /* dem_domain_adopt: the next dem_step_move rebuilds the list */
    int n, nb, nw, cap;
    double k, kb, dt_crit;    /* dem_critical_dt and the stiffnesses it was computed for */
} dem__prepared;

typedef struct dem_system {
    dem_particles p;
    dem_bonds b;
    dem_walls w;
    dem_contacts c;
    dem_params prm;
    void *work;              /* dem_work_bytes(&s) bytes, aligned to a double */
    size_t work_bytes;       /* its length */
    int *broken_list;        /* optional: bonds that broke in the last step (NULL: not listed) */
    int broken_cap;          /* capacity of broken_list */
    int n_broken;            /* bonds that broke in the last step (all counted, even past cap) */
    long n_broken_total;     /* since dem_prepare */
    int n_touching;          /* contacts (overlapping pairs, disks and walls) at the last evaluation */
    long rebuilds;           /* Verlet list rebuilds since dem_prepare */
    double t;                /* time, s, advanced by dem_step */
    dem_domain dom;          /* sub-domain of a distributed run; zero: the whole sample */
    dem__prepared prep;
} dem_system;

/* The state of one bond: tension fn (N, > 0 pulls the disks together),
   shear force fs (N, on disk j along t = (-n_y, n_x)), bending moment m (N m),
   the stresses on its section and its stored energy (J). */
typedef struct dem_bond_state {
    double nx, ny, d;        /* unit vector i -> j, distance */
    double fn, fs, m;
    double s_shear, bend;    /* shear displacement s (m), relative rotation b (rad) */
    double sigma, tau;       /* tensile stress fn/A + |m| R_b / I, shear stress |fs| / A, Pa */
    double energy;
} dem_bond_state;

/* Everything a host reads back (dem_get_stats). */
typedef struct dem_stats {
    double kinetic;          /* sum m v^2 / 2, J */
    double rotational;       /* sum I omega^2 / 2, J */
    double bond;             /* springs of the intact bonds, J */
    double contact;          /* kn overlap^2 / 2 + kt ut^2 / 2 over touching pairs, J */
    double total;            /* the four above */
    double px, py;           /* linear momentum of the disks, kg m/s */
    double lz;               /* angular momentum about the origin, sum m (x vy - y vx) + I omega */
    int n_touching;          /* overlapping pairs (disks and walls) at the last force evaluation */
    int n_broken;            /* bonds broken in the last step */
    long n_broken_total;     /* bonds broken since dem_prepare */
    long rebuilds;           /* Verlet list rebuilds since dem_prepare */
    double t;                /* time, s */
} dem_stats;

/* ==== status text, defaults ================================================== */

DEM_FN const char *dem_status_message(int status) {
    switch (status) {
#define DEM__CASE(name, value, text) case value: return #name ": " text;
        DEM__STATUS_LIST(DEM__CASE)
#undef DEM__CASE
    default: return "unknown dem status";
    }
}

/* Unit stiffnesses, e = 1 (no dashpot), mu = 0.5, bonds of unit stiffness
   and unbreakable, lambda = 1, no damping, no gravity, skin 0.1 m, rotation
   on, dt limited to dem_critical_dt: set every field in your units. */
DEM_FN dem_params dem_default_params(void) {
    dem_params q;
    memset(&q, 0, sizeof q);
    q.contact_kn = 1; q.contact_kt = 1; q.restitution = 1;
    q.friction = 0.5; q.wall_friction = 0.5;
    q.bond_kn = 1; q.bond_ks = 1; q.bond_kb = 0; q.bond_lambda = 1;
    q.bond_tensile_strength = HUGE_VAL; q.bond_shear_strength = HUGE_VAL;
    q.local_damping = 0; q.viscous_damping = 0;
    q.gravity_x = 0; q.gravity_y = 0;
    q.skin = 0.1;
    q.rotation = 1;
    q.allow_large_dt = 0;
    return q;
}

/* An empty system with dem_default_params(); point its views at your arrays. */
DEM_FN dem_system dem_default_system(void) {
    dem_system s;
    memset(&s, 0, sizeof s);
    s.prm = dem_default_params();
    return s;
}

/* The paper's sample: 68 sealed rows of 30 and 29 disks of radius 1 m. */
DEM_FN dem_hex dem_default_hex(void) {
    dem_hex h;
    memset(&h, 0, sizeof h);
    h.rows = 68; h.cols = 30; h.radius = 1; h.periodic_x = 0;
    return h;
}

/* The paper's circular sample: R = 48 m from disks of radius 1 m (2083 disks). */
DEM_FN dem_disc dem_default_disc(void) {
    dem_disc d;
    memset(&d, 0, sizeof d);
    d.radius = 48; d.disk_radius = 1;
    return d;
}

/* 300 disks with radii in [0.5, 1] m in a square box, seed 1. */
DEM_FN dem_pack_spec dem_default_pack_spec(void) {
    dem_pack_spec sp;
    memset(&sp, 0, sizeof sp);
    sp.n = 300; sp.r_min = 0.5; sp.r_max = 1; sp.aspect = 1; sp.seed = 1;
    return sp;
}

/* ==== small helpers ========================================================== */

DEM_FN int dem__finite(double v) { return v == v && v - v == 0; }
DEM_FN double dem__real_max(void) { return sizeof(dem_real) < sizeof(double) ? (double)FLT_MAX : DBL_MAX; }
DEM_FN int dem__flag(const dem_particles *p, int i) { return p->flag ? (int)p->flag[i] : DEM_FREE; }
DEM_FN int dem__wmode(const dem_walls *w, int k) { return w->mode ? (int)w->mode[k] : DEM_WALL_VELOCITY; }

/* ==== the hexagonal packing ================================================== */

DEM_FN dem_real dem_hex_cell_area(dem_real r) { return (dem_real)(2 * sqrt(3.0)) * r * r; }
DEM_FN dem_real dem_hex_row_spacing(dem_real r) { return (dem_real)sqrt(3.0) * r; }
/* Width of the sample: 2 r cols (the period when periodic_x). */
DEM_FN dem_real dem_hex_width(const dem_hex *h) { return 2 * h->radius * (dem_real)h->cols; }

/* A valid spec whose every coordinate is finite in dem_real (twice the
   extent is, so that rounding in the build cannot reach infinity). */
DEM_FN int dem__hex_valid(const dem_hex *h) {
    double r, width2, height2;
    if (!h || h->rows < 1 || h->cols < 1) return 0;
    r = (double)h->radius;
    if (!(r > 0) || !dem__finite(r)) return 0;
    width2 = 4 * r * (double)h->cols;
    height2 = 4 * r + 2 * DEM__SQRT3 * r * (double)(h->rows - 1);
    if (!(width2 <= dem__real_max()) || !(height2 <= dem__real_max())) return 0;
    if (h->periodic_x) return h->cols >= 3;
    return h->rows == 1 || h->cols >= 2;
}

DEM_FN int dem__hex_row_count(const dem_hex *h, int k) {
    return h->periodic_x || k % 2 == 0 ? h->cols : h->cols - 1;
}

/* Counted in double (exact below 2^53), so that no int can overflow. */
DEM_FN int dem_hex_counts(const dem_hex *h, int *n_particles, int *n_links) {
    double np, nl;
    if (!dem__hex_valid(h)) return DEM_ERR_INVALID_ARGUMENT;
    if (h->periodic_x) {
        np = (double)h->rows * (double)h->cols;
        nl = np + 2.0 * (double)(h->rows - 1) * (double)h->cols;
    } else {
        double even = (double)(h->rows / 2 + h->rows % 2), odd = (double)(h->rows / 2);
        np = even * (double)h->cols + odd * (double)(h->cols - 1);
        nl = even * (double)(h->cols - 1) + odd * (double)(h->cols - 2 > 0 ? h->cols - 2 : 0) +
             2.0 * (double)(h->rows - 1) * (double)(h->cols - 1);
    }
    if (np > (double)INT_MAX || nl > (double)INT_MAX) return DEM_ERR_TOO_LARGE;
    if (n_particles) *n_particles = (int)np;
    if (n_links) *n_links = (int)nl;
    return DEM_OK;
}

/* Index of disk i of row k, with i taken modulo the row when periodic (i is
   within one of the row's range); -1 when the disk does not exist. Row
   starts are computed in long long: 2 cols - 1 overflows an int before the
   disk count does. */
DEM_FN int dem__hex_index(const dem_hex *h, int k, int i) {
    int n = dem__hex_row_count(h, k);
    long long start = h->periodic_x ? (long long)k * h->cols
                                    : (long long)(k / 2) * (2LL * h->cols - 1) + (long long)(k % 2) * h->cols;
    if (h->periodic_x) {
        if (i < 0) i += n;
        else if (i >= n) i -= n;
    }
    if (i < 0 || i >= n) return -1;
    return (int)(start + i);
}

/* The centre of disk i of row k. */
DEM_FN void dem__hex_site(const dem_hex *h, int k, int i, dem_real *x, dem_real *y) {
    dem_real r = h->radius;
    /* odd rows sit r to the right (sealed) or r to the left (periodic) of even rows */
    dem_real x0 = k % 2 == 0 ? r : (h->periodic_x ? 0 : 2 * r);
    *x = x0 + 2 * r * (dem_real)i;
    *y = r + dem_hex_row_spacing(r) * (dem_real)k;
}

/* Writes positions (and row numbers, if row != NULL) and links. Fails with
   DEM_ERR_CAPACITY, writing nothing, when a buffer is too small. */
DEM_FN int dem_hex_build(const dem_hex *h, dem_real *x, dem_real *y, int *row, int cap_particles,
                         int *li, int *lj, int cap_links) {
    int np, nl, k, i, m = 0, p = 0;
    int st = dem_hex_counts(h, &np, &nl);
    if (st) return st;
    if (!x || !y || (nl > 0 && (!li || !lj))) return DEM_ERR_INVALID_ARGUMENT;
    if (cap_particles < np || cap_links < nl) return DEM_ERR_CAPACITY;
    for (k = 0; k < h->rows; ++k) {
        int n = dem__hex_row_count(h, k);
        /* in an odd row, disk i touches disks i+up and i+up+1 of the next row */
        int up = k % 2 == 0 ? (h->periodic_x ? 0 : -1) : (h->periodic_x ? -1 : 0);
        for (i = 0; i < n; ++i, ++p) {
            int right = dem__hex_index(h, k, i + 1), a, b;
            dem__hex_site(h, k, i, &x[p], &y[p]);
            if (row) row[p] = k;
            if (right >= 0) { li[m] = p; lj[m] = right; ++m; }
            if (k + 1 == h->rows) continue;
            /* upper neighbours at x -/+ r */
            a = dem__hex_index(h, k + 1, i + up);
            b = dem__hex_index(h, k + 1, i + up + 1);
            if (a >= 0) { li[m] = p; lj[m] = a; ++m; }
            if (b >= 0) { li[m] = p; lj[m] = b; ++m; }
        }
    }
    return m == nl ? DEM_OK : DEM_ERR_INVALID_ARGUMENT;
}

/* ==== the disc =================================================================

   Built from the lattice coordinates, without scratch: the kept disks of a
   row are one run of columns (the distance to the centre falls, then rises,
   along a row, and rounding is monotonic), so a disk's index in the disc is
   its row's first index plus its offset in the row's run, and a pass over
   the rows with the runs of the rows below and above gives every link and
   every lost neighbour. */

typedef struct dem__disc_cut {
    dem_hex h;                /* the sealed block the disc is cut from */
    double cx, cy, r2max;     /* the centre disk; the squared radius kept, in units of r^2 */
} dem__disc_cut;

typedef struct dem__disc_run {
    int lo, n, base;          /* first kept column, kept disks, index of the first in the disc */
} dem__disc_run;

/* The squared distance of disk i of row k from the centre, in units of r^2
   (so that it cannot overflow for any radius). */
DEM_FN double dem__disc_r2(const dem__disc_cut *g, int k, int i) {
    dem_real x, y;
    double dx, dy, r = (double)g->h.radius;
    dem__hex_site(&g->h, k, i, &x, &y);
    dx = ((double)x - g->cx) / r; dy = ((double)y - g->cy) / r;
    return dx * dx + dy * dy;
}

DEM_FN int dem__disc_setup(const dem_disc *d, dem__disc_cut *g) {
    double r, R, q_rows, q_cols, best = HUGE_VAL, cx, cy;
    int i, kc, centre = 0, st;
    dem_real x, y;
    if (!d) return DEM_ERR_INVALID_ARGUMENT;
    r = (double)d->disk_radius; R = d->radius;
    if (!(r > 0) || !dem__finite(r) || !(R > 0) || !dem__finite(R)) return DEM_ERR_INVALID_ARGUMENT;
    q_rows = R / (DEM__SQRT3 * r); q_cols = R / r;
    if (!(q_rows < 1e9) || !(q_cols < 2e9)) return DEM_ERR_TOO_LARGE;
    g->h = dem_default_hex();
    g->h.rows = 2 * (int)q_rows + 5; g->h.cols = (int)q_cols + 4;
    g->h.radius = d->disk_radius; g->h.periodic_x = 0;
    if ((st = dem_hex_counts(&g->h, NULL, NULL)) != DEM_OK) return st;
    /* the middle row holds the disk nearest the block's middle (the rows
       next to it are sqrt(3) r away, its disks at most r) */
    kc = g->h.rows / 2;
    cx = (double)g->h.cols * r; cy = r + kc * DEM__SQRT3 * r;
    g->cx = cx; g->cy = cy;
    for (i = 0; i < dem__hex_row_count(&g->h, kc); ++i) {
        double r2 = dem__disc_r2(g, kc, i);
        if (r2 < best) { best = r2; centre = i; }
    }
    dem__hex_site(&g->h, kc, centre, &x, &y);
    g->cx = (double)x; g->cy = (double)y;
    g->r2max = q_cols * q_cols * (1 + 1e-12);
    return DEM_OK;
}

/* The first column of row k in [lo, hi) whose disk keeps (want_in) or
   leaves the disc, the kept ones being a suffix (want_in) or a prefix of the
   range; hi when there is none. */
DEM_FN int dem__disc_bisect(const dem__disc_cut *g, int k, int lo, int hi, int want_in) {
    while (lo < hi) {
        int mid = lo + (hi - lo) / 2;
        if ((dem__disc_r2(g, k, mid) <= g->r2max) == want_in) hi = mid;
        else lo = mid + 1;
    }
    return lo;
}

/* The run of kept disks of row k (none outside the block). Along a row the
   centres' x rise with the column and rounding keeps that order, so the
   squared distance (as computed) does not rise up to the first disk right of
   the centre (m) and does not fall from there: the kept disks are a suffix
   of [0, m) and a prefix of [m, n), found by bisection. */
DEM_FN dem__disc_run dem__disc_run_of(const dem__disc_cut *g, int k, int base) {
    dem__disc_run run;
    int n, lo = 0, hi, m, a, b;
    run.lo = 0; run.n = 0; run.base = base;
    if (k < 0 || k >= g->h.rows) return run;
    n = dem__hex_row_count(&g->h, k);
    hi = n;
    while (lo < hi) { /* m: the first column with x >= the centre's */
        int mid = lo + (hi - lo) / 2;
        dem_real x, y;
        dem__hex_site(&g->h, k, mid, &x, &y);
        if ((double)x >= g->cx) hi = mid;
        else lo = mid + 1;
    }
    m = lo;
    a = dem__disc_bisect(g, k, 0, m, 1);
    b = dem__disc_bisect(g, k, m, n, 0); /* one past the kept prefix of [m, n) */
    if (a < m) { run.lo = a; run.n = b - a; }
    else if (b > m) { run.lo = m; run.n = b - m; }
    return run;
}

/* The columns i of run r with i + off in run s. */
DEM_FN int dem__disc_overlap(const dem__disc_run *r, const dem__disc_run *s, int off) {
    long long lo = (long long)r->lo + off, hi = (long long)r->lo + r->n + off;
    if (lo < s->lo) lo = s->lo;
    if (hi > (long long)s->lo + s->n) hi = (long long)s->lo + s->n;
    return hi > lo ? (int)(hi - lo) : 0;
}

DEM_FN int dem__disc_in(const dem__disc_run *run, int i) { return i >= run->lo && i < run->lo + run->n; }
DEM_FN int dem__disc_index(const dem__disc_run *run, int i) { return run->base + i - run->lo; }

/* One pass over the rows: counts (x == NULL: O(rows log columns)), or
   positions, lost neighbours (if lost != NULL) and links. */
DEM_FN void dem__disc_pass(const dem__disc_cut *g, dem_real *x, dem_real *y, unsigned char *lost, int *li,
                           int *lj, int *np, int *nl) {
    dem__disc_run below = dem__disc_run_of(g, -1, 0), row = dem__disc_run_of(g, 0, 0), above;
    int k, i, m = 0;
    for (k = 0; k < g->h.rows; ++k) {
        /* sealed rows: the neighbours of disk i in the rows below and above are
           i - 1, i (even rows) or i, i + 1 (odd rows) */
        int off = k % 2 == 0 ? -1 : 0;
        above = dem__disc_run_of(g, k + 1, row.base + row.n);
        if (!x) { /* counting: the links of a row in closed form */
            m += (row.n > 0 ? row.n - 1 : 0) + dem__disc_overlap(&row, &above, off) +
                 dem__disc_overlap(&row, &above, off + 1);
            below = row;
            row = above;
            continue;
        }
        for (i = row.lo; i < row.lo + row.n; ++i) {
            int p = dem__disc_index(&row, i), right = dem__disc_in(&row, i + 1);
            int ul = dem__disc_in(&above, i + off), ur = dem__disc_in(&above, i + off + 1);
            dem_real sx, sy;
            dem__hex_site(&g->h, k, i, &sx, &sy);
            x[p] = (dem_real)((double)sx - g->cx);
            y[p] = (dem_real)((double)sy - g->cy);
            if (lost)
                lost[p] = (unsigned char)(6 - right - dem__disc_in(&row, i - 1) - ul - ur -
                                          dem__disc_in(&below, i + off) - dem__disc_in(&below, i + off + 1));
            if (right) { li[m] = p; lj[m] = p + 1; }
            if (ul) { li[m + right] = p; lj[m + right] = dem__disc_index(&above, i + off); }
            if (ur) { li[m + right + ul] = p; lj[m + right + ul] = dem__disc_index(&above, i + off + 1); }
            m += right + ul + ur;
        }
        below = row;
        row = above;
    }
    *np = row.base;
    *nl = m;
}

DEM_FN int dem_disc_counts(const dem_disc *d, int *n_particles, int *n_links) {
    dem__disc_cut g;
    int st = dem__disc_setup(d, &g), np, nl;
    if (st) return st;
    dem__disc_pass(&g, NULL, NULL, NULL, NULL, NULL, &np, &nl);
    if (n_particles) *n_particles = np;
    if (n_links) *n_links = nl;
    return DEM_OK;
}

/* Writes the positions (relative to the centre disk), lost[i] (if lost !=
   NULL: the lattice neighbours disk i lost in the cut, > 0 on the rim) and
   the links. Fails with DEM_ERR_CAPACITY, writing nothing, when a buffer is
   too small. */
DEM_FN int dem_disc_build(const dem_disc *d, dem_real *x, dem_real *y, unsigned char *lost, int cap_particles,
                          int *li, int *lj, int cap_links) {
    dem__disc_cut g;
    int st = dem__disc_setup(d, &g), np, nl;
    if (st) return st;
    dem__disc_pass(&g, NULL, NULL, NULL, NULL, NULL, &np, &nl);
    if (!x || !y || (nl > 0 && (!li || !lj))) return DEM_ERR_INVALID_ARGUMENT;
    if (cap_particles < np || cap_links < nl) return DEM_ERR_CAPACITY;
    dem__disc_pass(&g, x, y, lost, li, lj, &np, &nl);
    return DEM_OK;
}

/* ==== work memory ============================================================== */

DEM_FN dem_real dem_disk_inertia(dem_real m, dem_real r) { return m * r * r / 2; }

/* Grid cells: 2n + 16, and at most INT_MAX - 1 so that a cell index is an int. */
DEM_FN size_t dem__cells_max(int n) {
    size_t c = 2 * (size_t)(n > 0 ? n : 0) + 16;
    return c < (size_t)INT_MAX - 1 ? c : (size_t)INT_MAX - 1;
}

/* Layout of the work block. */
typedef struct dem__work {
    int *cell_start, *cell_list;   /* the grid (scratch of a rebuild) */
    int *bond_start, *bond_adj;    /* each disk's bonds (scratch of a rebuild and of dem_check) */
    int *old_start;                /* the old list's index (scratch of a rebuild) */
    int *ni, *nj, *nbond;          /* the list under construction (scratch of a rebuild) */
    dem_real *nut;                 /* its tangential springs (scratch of a rebuild) */
    dem_real *xref, *yref, *wref;  /* disks' and walls' positions at the last rebuild (state) */
    dem_real *bphi, *bux, *buy;    /* each bond's tracked angle and direction (state) */
#if DEM__THREADS
    /* owner computes (see THREADS AND SPEED): each bond's and each entry's result
       (scratch of a force evaluation), and who owns them (state, from the
       last rebuild) */
    dem_real *bfx, *bfy, *btqi, *btqj; /* bond k: force on its disk j, torques on i and j */
    unsigned char *bstat;          /* bond k: DEM__OUT_* */
    int *bspecial;                 /* block of bonds: how many broke or were bad */
    int *own_start, *own_bond;     /* each disk's bonds, ascending, 2 k + (1 if it is the bond's disk j) */
    dem_real *cfx, *cfy, *cti, *ctj; /* entry k: force on its second body, torque taken from i and j */
    unsigned char *cstat;          /* entry k: DEM__OUT_* */
    int *own_first;                /* the entries of disk i as their first disk: own_first[i] .. own_first[i + 1] - 1 */
    int *own_second, *own_entry;   /* each disk's entries as their second disk, ascending */
    int *wall_start, *wall_entry;  /* each wall's entries, ascending */
    int *scan_start;               /* the entries of each disk in the list under construction (scratch of a rebuild) */
#endif
    size_t ncells_max;
} dem__work;

/* The offset of the next sub-array of count elements of size bytes, at a
   multiple of DEM__LINE from *off; *ok = 0 when the sizes overflow. */
DEM_FN size_t dem__carve(size_t *off, size_t count, size_t size, int *ok) {
    size_t at;
    if (*off > SIZE_MAX - (DEM__LINE - 1)) { *ok = 0; return 0; }
    at = (*off + (DEM__LINE - 1)) / DEM__LINE * DEM__LINE;
    if (count > (SIZE_MAX - at) / size) { *ok = 0; return 0; }
    *off = at + count * size;
    return at;
}

/* The sub-arrays of a work block, in their order. */
enum {
    DEM__W_CELL_START, DEM__W_CELL_LIST, DEM__W_BOND_START, DEM__W_BOND_ADJ, DEM__W_OLD_START, DEM__W_NI,
    DEM__W_NJ, DEM__W_NBOND, DEM__W_NUT, DEM__W_XREF, DEM__W_YREF, DEM__W_WREF, DEM__W_BPHI, DEM__W_BUX,
    DEM__W_BUY,
#if DEM__THREADS
    DEM__W_BFX, DEM__W_BFY, DEM__W_BTQI, DEM__W_BTQJ, DEM__W_BSTAT, DEM__W_BSPECIAL, DEM__W_OWN_START,
    DEM__W_OWN_BOND, DEM__W_CFX, DEM__W_CFY, DEM__W_CTI, DEM__W_CTJ, DEM__W_CSTAT, DEM__W_OWN_FIRST,
    DEM__W_OWN_SECOND, DEM__W_OWN_ENTRY, DEM__W_WALL_START, DEM__W_WALL_ENTRY, DEM__W_SCAN_START,
#endif
    DEM__W_PARTS
};

/* The bytes a block for these counts needs (0 when a count is negative or the
   size overflows), and the sub-arrays inside base when base != NULL. */
DEM_FN size_t dem__plan(int n, int nb, int nw, int cap, void *base, dem__work *wk) {
    size_t off = 0, at[DEM__W_PARTS], un, unb, unw, ucap, cells, ublk;
    const size_t I = sizeof(int), R = sizeof(dem_real);
    int ok = 1;
    if (n < 0 || nb < 0 || nw < 0 || cap < 0) return 0;
    un = (size_t)n; unb = (size_t)nb; unw = (size_t)nw; ucap = (size_t)cap;
    ublk = (unb + DEM__BOND_BLOCK - 1) / DEM__BOND_BLOCK * DEM__BOND_BLOCK; /* the bond pass reads whole blocks */
    cells = dem__cells_max(n);
    at[DEM__W_CELL_START] = dem__carve(&off, cells + 1, I, &ok);
    at[DEM__W_CELL_LIST] = dem__carve(&off, un, I, &ok);
    at[DEM__W_BOND_START] = dem__carve(&off, un + 1, I, &ok);
    at[DEM__W_BOND_ADJ] = dem__carve(&off, unb, 2 * I, &ok);
    at[DEM__W_OLD_START] = dem__carve(&off, un + 1, I, &ok);
    at[DEM__W_NI] = dem__carve(&off, ucap, I, &ok);
    at[DEM__W_NJ] = dem__carve(&off, ucap, I, &ok);
    at[DEM__W_NBOND] = dem__carve(&off, ucap, I, &ok);
    at[DEM__W_NUT] = dem__carve(&off, ucap, R, &ok);
    at[DEM__W_XREF] = dem__carve(&off, un, R, &ok);
    at[DEM__W_YREF] = dem__carve(&off, un, R, &ok);
    at[DEM__W_WREF] = dem__carve(&off, unw, 2 * R, &ok);
    at[DEM__W_BPHI] = dem__carve(&off, ublk, R, &ok);
    at[DEM__W_BUX] = dem__carve(&off, ublk, R, &ok);
    at[DEM__W_BUY] = dem__carve(&off, ublk, R, &ok);
#if DEM__THREADS
    at[DEM__W_BFX] = dem__carve(&off, unb, R, &ok);
    at[DEM__W_BFY] = dem__carve(&off, unb, R, &ok);
    at[DEM__W_BTQI] = dem__carve(&off, unb, R, &ok);
    at[DEM__W_BTQJ] = dem__carve(&off, unb, R, &ok);
    at[DEM__W_BSTAT] = dem__carve(&off, unb, 1, &ok);
    at[DEM__W_BSPECIAL] = dem__carve(&off, ublk / DEM__BOND_BLOCK, I, &ok);
    at[DEM__W_OWN_START] = dem__carve(&off, un + 1, I, &ok);
    at[DEM__W_OWN_BOND] = dem__carve(&off, unb, 2 * I, &ok);
    at[DEM__W_CFX] = dem__carve(&off, ucap, R, &ok);
    at[DEM__W_CFY] = dem__carve(&off, ucap, R, &ok);
    at[DEM__W_CTI] = dem__carve(&off, ucap, R, &ok);
    at[DEM__W_CTJ] = dem__carve(&off, ucap, R, &ok);
    at[DEM__W_CSTAT] = dem__carve(&off, ucap, 1, &ok);
    at[DEM__W_OWN_FIRST] = dem__carve(&off, un + 1, I, &ok);
    at[DEM__W_OWN_SECOND] = dem__carve(&off, un + 1, I, &ok);
    at[DEM__W_OWN_ENTRY] = dem__carve(&off, ucap, I, &ok);
    at[DEM__W_WALL_START] = dem__carve(&off, unw + 1, I, &ok);
    at[DEM__W_WALL_ENTRY] = dem__carve(&off, ucap, I, &ok);
    at[DEM__W_SCAN_START] = dem__carve(&off, un + 1, I, &ok);
#endif
    if (!ok) return 0;
    if (base && wk) {
        char *b = (char *)base;
#define DEM__AT(type, part) ((type *)(void *)(b + at[part]))
        wk->cell_start = DEM__AT(int, DEM__W_CELL_START);
        wk->cell_list = DEM__AT(int, DEM__W_CELL_LIST);
        wk->bond_start = DEM__AT(int, DEM__W_BOND_START);
        wk->bond_adj = DEM__AT(int, DEM__W_BOND_ADJ);
        wk->old_start = DEM__AT(int, DEM__W_OLD_START);
        wk->ni = DEM__AT(int, DEM__W_NI);
        wk->nj = DEM__AT(int, DEM__W_NJ);
        wk->nbond = DEM__AT(int, DEM__W_NBOND);
        wk->nut = DEM__AT(dem_real, DEM__W_NUT);
        wk->xref = DEM__AT(dem_real, DEM__W_XREF);
        wk->yref = DEM__AT(dem_real, DEM__W_YREF);
        wk->wref = DEM__AT(dem_real, DEM__W_WREF);
        wk->bphi = DEM__AT(dem_real, DEM__W_BPHI);
        wk->bux = DEM__AT(dem_real, DEM__W_BUX);
        wk->buy = DEM__AT(dem_real, DEM__W_BUY);
#if DEM__THREADS
        wk->bfx = DEM__AT(dem_real, DEM__W_BFX);
        wk->bfy = DEM__AT(dem_real, DEM__W_BFY);
        wk->btqi = DEM__AT(dem_real, DEM__W_BTQI);
        wk->btqj = DEM__AT(dem_real, DEM__W_BTQJ);
        wk->bstat = DEM__AT(unsigned char, DEM__W_BSTAT);
        wk->bspecial = DEM__AT(int, DEM__W_BSPECIAL);
        wk->own_start = DEM__AT(int, DEM__W_OWN_START);
        wk->own_bond = DEM__AT(int, DEM__W_OWN_BOND);
        wk->cfx = DEM__AT(dem_real, DEM__W_CFX);
        wk->cfy = DEM__AT(dem_real, DEM__W_CFY);
        wk->cti = DEM__AT(dem_real, DEM__W_CTI);
        wk->ctj = DEM__AT(dem_real, DEM__W_CTJ);
        wk->cstat = DEM__AT(unsigned char, DEM__W_CSTAT);
        wk->own_first = DEM__AT(int, DEM__W_OWN_FIRST);
        wk->own_second = DEM__AT(int, DEM__W_OWN_SECOND);
        wk->own_entry = DEM__AT(int, DEM__W_OWN_ENTRY);
        wk->wall_start = DEM__AT(int, DEM__W_WALL_START);
        wk->wall_entry = DEM__AT(int, DEM__W_WALL_ENTRY);
        wk->scan_start = DEM__AT(int, DEM__W_SCAN_START);
#endif
#undef DEM__AT
        wk->ncells_max = cells;
    }
    return off;
}

/* Bytes of s.work for the present counts (covers dem_check, dem_prepare and
   dem_step); 0 when a count is negative or the size would overflow. */
DEM_FN size_t dem_work_bytes(const dem_system *s) {
    return s ? dem__plan(s->p.n, s->b.n, s->w.n, s->c.cap, NULL, NULL) : 0;
}

/* The block's layout, after checking its length and alignment. */
DEM_FN int dem__work_of(const dem_system *s, dem__work *wk) {
    size_t need = dem__plan(s->p.n, s->b.n, s->w.n, s->c.cap, NULL, NULL);
    if (!need || !s->work || s->work_bytes < need) return DEM_ERR_WORK_SIZE;
    if ((uintptr_t)s->work % DEM__ALIGN != 0) return DEM_ERR_INVALID_ARGUMENT;
    dem__plan(s->p.n, s->b.n, s->w.n, s->c.cap, s->work, wk);
    return DEM_OK;
}

/* ==== validation ================================================================ */

/* Null pointers and negative counts (cheap, run by every call). */
DEM_FN int dem__check_views(const dem_system *s) {
    const dem_particles *p;
    if (!s) return DEM_ERR_INVALID_ARGUMENT;
    p = &s->p;
    if (p->n < 0 || s->b.n < 0 || s->w.n < 0 || s->c.cap < 0) return DEM_ERR_INVALID_ARGUMENT;
    if (p->n > 0 && (!p->x || !p->y || !p->vx || !p->vy || !p->theta || !p->omega || !p->fx ||
                     !p->fy || !p->torque || !p->radius || !p->mass || !p->inertia))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->b.n > 0 && (!s->b.i || !s->b.j || !s->b.rest || !s->b.ai || !s->b.aj || !s->b.broken))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->w.n > 0 && (!s->w.px || !s->w.py || !s->w.nx || !s->w.ny || !s->w.vx || !s->w.vy ||
                       !s->w.fx || !s->w.fy))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->c.cap > 0 && (!s->c.i || !s->c.j || !s->c.bond || !s->c.ut)) return DEM_ERR_INVALID_ARGUMENT;
    if (s->broken_cap < 0 || (s->broken_cap > 0 && !s->broken_list)) return DEM_ERR_INVALID_ARGUMENT;
    return DEM_OK;
}

/* The parameters (O(1): run by every step, since they may change between steps). */
DEM_FN int dem__check_params(const dem_params *q) {
    double nonneg[9];
    int k;
    nonneg[0] = q->contact_kn; nonneg[1] = q->contact_kt; nonneg[2] = q->friction;
    nonneg[3] = q->wall_friction; nonneg[4] = q->bond_kn; nonneg[5] = q->bond_ks;
    nonneg[6] = q->bond_kb; nonneg[7] = q->viscous_damping; nonneg[8] = q->bond_lambda;
    for (k = 0; k < 9; ++k)
        if (!dem__finite(nonneg[k]) || nonneg[k] < 0) return DEM_ERR_BAD_PARAMS;
    if (!(q->restitution > 0 && q->restitution <= 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->local_damping >= 0 && q->local_damping < 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_tensile_strength > 0) || !(q->bond_shear_strength > 0)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_lambda > 0)) return DEM_ERR_BAD_PARAMS;
    if (!dem__finite(q->gravity_x) || !dem__finite(q->gravity_y)) return DEM_ERR_BAD_PARAMS;
    if (!(q->skin > 0) || !dem__finite(q->skin)) return DEM_ERR_BAD_PARAMS;
    if (q->rotation != 0 && q->rotation != 1) return DEM_ERR_BAD_PARAMS;
    if (q->allow_large_dt != 0 && q->allow_large_dt != 1) return DEM_ERR_BAD_PARAMS;
    return DEM_OK;
}

/* Particles: sizes, flags, a finite state, and a bounding box whose width
   and height are finite (the neighbour grid divides them into cells). */
DEM_FN int dem__check_particles(const dem_system *s, long *where) {
    const dem_particles *p = &s->p;
    double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
    int k;
    for (k = 0; k < p->n; ++k) {
        int f = dem__flag(p, k);
        double x = (double)p->x[k], y = (double)p->y[k];
        *where = k;
        if (!(p->radius[k] > 0) || !dem__finite((double)p->radius[k]) || !(p->mass[k] > 0) ||
            !dem__finite((double)p->mass[k]) || !(p->inertia[k] > 0) || !dem__finite((double)p->inertia[k]) ||
            (f != DEM_FREE && f != DEM_FIXED && f != DEM_GHOST))
            return DEM_ERR_BAD_PARTICLE;
        if (!dem__finite(x) || !dem__finite(y) || !dem__finite((double)p->vx[k]) ||
            !dem__finite((double)p->vy[k]) || !dem__finite((double)p->theta[k]) ||
            !dem__finite((double)p->omega[k]) || (p->fx_ext && !dem__finite((double)p->fx_ext[k])) ||
            (p->fy_ext && !dem__finite((double)p->fy_ext[k])) ||
            (p->torque_ext && !dem__finite((double)p->torque_ext[k])))
            return DEM_ERR_BAD_STATE;
        if (k == 0 || x < xmin) xmin = x;
        if (k == 0 || x > xmax) xmax = x;
        if (k == 0 || y < ymin) ymin = y;
        if (k == 0 || y > ymax) ymax = y;
        if (!dem__finite(xmax - xmin) || !dem__finite(ymax - ymin)) return DEM_ERR_BAD_STATE;
    }
    *where = -1;
    return DEM_OK;
}

/* Bonds: indices, self bonds, strength factors and (check_rest) the rest
   lengths and angles dem_bonds_init writes. */
DEM_FN int dem__check_bonds(const dem_system *s, int check_rest, long *where) {
    int k;
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        *where = k;
        if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n || a == c) return DEM_ERR_BAD_BOND;
        if (check_rest && (!(s->b.rest[k] > 0) || !dem__finite((double)s->b.rest[k]) ||
                           !dem__finite((double)s->b.ai[k]) || !dem__finite((double)s->b.aj[k])))
            return DEM_ERR_BAD_BOND;
        if (s->b.strength && (!(s->b.strength[k] > 0) || !dem__finite((double)s->b.strength[k])))
            return DEM_ERR_BAD_BOND;
    }
    *where = -1;
    return DEM_OK;
}

DEM_FN int dem__check_walls(const dem_system *s, long *where) {
    const dem_walls *wl = &s->w;
    int k;
    for (k = 0; k < wl->n; ++k) {
        double nn = (double)wl->nx[k] * (double)wl->nx[k] + (double)wl->ny[k] * (double)wl->ny[k];
        int m = dem__wmode(wl, k);
        *where = k;
        if (!(fabs(nn - 1) < 1e-6) || !dem__finite((double)wl->px[k]) || !dem__finite((double)wl->py[k]) ||
            !dem__finite((double)wl->vx[k]) || !dem__finite((double)wl->vy[k]) ||
            (m != DEM_WALL_VELOCITY && m != DEM_WALL_FORCE))
            return DEM_ERR_BAD_WALL;
        if (m == DEM_WALL_FORCE &&
            (!wl->mass || !wl->fext_x || !wl->fext_y || !(wl->mass[k] > 0) || !dem__finite((double)wl->mass[k]) ||
             !dem__finite((double)wl->fext_x[k]) || !dem__finite((double)wl->fext_y[k])))
            return DEM_ERR_BAD_WALL;
    }
    *where = -1;
    return DEM_OK;
}

/* The lowest bond joining a pair that an earlier-listed bond of the same
   particle already joins, or -1: start/adj list each particle's bonds (CSR),
   stamp (n ints of scratch) marks the partners met so far, O(n + n_bonds).
   Shared by the 2D and the 3D checks. */
DEM_FN long dem__first_repeated_bond(int n, const int *bi, const int *bj, const int *start, const int *adj,
                                     int *stamp) {
    long first = -1;
    int a, o;
    for (a = 0; a < n; ++a) stamp[a] = -1;
    for (a = 0; a < n; ++a)
        for (o = start[a]; o < start[a + 1]; ++o) {
            int q = adj[o], other = bi[q] == a ? bj[q] : bi[q];
            if (stamp[other] != a) stamp[other] = a;
            else if (first < 0 || q < first) first = q;
        }
    return first;
}

/* The same pair bonded twice (in either order): each disk's bonds to higher
   disks, in bond order, by a counting sort in the work block's scratch; a
   stamp per disk finds a repeat in O(n + n_bonds). *where is the lowest bond
   that repeats an earlier one. Writes only scratch (never the state a run
   carries), so a check between steps changes nothing. */
DEM_FN int dem__check_duplicates(const dem_system *s, const dem__work *wk, long *where) {
    int n = s->p.n, k, a;
    int *start = wk->bond_start, *adj = wk->bond_adj;
    long first;
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->b.n; ++k) {
        int lo = s->b.i[k] < s->b.j[k] ? s->b.i[k] : s->b.j[k];
        start[lo + 1]++;
    }
    for (a = 0; a < n; ++a) start[a + 1] += start[a];
    for (k = 0; k < s->b.n; ++k) {
        int lo = s->b.i[k] < s->b.j[k] ? s->b.i[k] : s->b.j[k];
        adj[start[lo]++] = k; /* start runs ahead; shifted back below */
    }
    for (a = n; a > 0; --a) start[a] = start[a - 1];
    start[0] = 0;
    first = dem__first_repeated_bond(n, s->b.i, s->b.j, start, adj, wk->cell_list);
    *where = first;
    return first < 0 ? DEM_OK : DEM_ERR_BAD_BOND;
}

/* The sub-domain s.dom: n_total 0 (whole sample, no DEM_GHOST disk) or at
   least p.n with a finite, non-empty frame dom.box (r_max > 0). */
DEM_FN int dem__check_dom(const dem_system *s, long *where) {
    const double *b = s->dom.box;
    int i;
    if (s->dom.n_total < 0 || (s->dom.n_total > 0 && s->dom.n_total < s->p.n)) return DEM_ERR_INVALID_ARGUMENT;
    if (s->dom.n_total == 0) {
        for (i = 0; i < s->p.n; ++i)
            if (dem__flag(&s->p, i) == DEM_GHOST) { *where = i; return DEM_ERR_INVALID_ARGUMENT; }
        return DEM_OK;
    }
    for (i = 0; i < 5; ++i)
        if (!dem__finite(b[i])) return DEM_ERR_INVALID_ARGUMENT;
    if (!(b[0] + b[1] >= 0 && b[2] + b[3] >= 0 && b[4] > 0)) return DEM_ERR_INVALID_ARGUMENT;
    return DEM_OK;
}

/* Everything dem_check checks, in its order. */
DEM_FN int dem__check_all(const dem_system *s, int check_rest, long *where) {
    dem__work wk;
    long w = -1;
    int st = dem__check_views(s);
    if (st == DEM_OK) st = dem__work_of(s, &wk);
    if (st == DEM_OK) st = dem__check_params(&s->prm);
    if (st == DEM_OK) st = dem__check_particles(s, &w);
    if (st == DEM_OK) st = dem__check_dom(s, &w);
    if (st == DEM_OK) st = dem__check_bonds(s, check_rest, &w);
    if (st == DEM_OK) st = dem__check_walls(s, &w);
    if (st == DEM_OK) st = dem__check_duplicates(s, &wk, &w);
    if (where) *where = st ? w : -1;
    return st;
}

/* Full validation, a pass over every array (not run by dem_step): views,
   work block, parameters, particles, bonds (rest lengths and angles
   included), walls, duplicate bonds, the sub-domain s.dom
   (DEM_ERR_INVALID_ARGUMENT: n_total negative or below p.n, a DEM_GHOST
   disk with n_total 0, a dom.box not finite or empty). On failure *where
   (if not NULL) is the offending particle, bond or wall, -1 for the
   parameters, the views, the work block or s.dom. Writes only the work block's scratch. */
DEM_FN int dem_check(const dem_system *s, long *where) { return dem__check_all(s, 1, where); }

/* dem_check without the bonds' rest lengths and reference angles, which
   dem_bonds_init writes: for validating a scene before bonding it. */
DEM_FN int dem_check_unbonded(const dem_system *s, long *where) { return dem__check_all(s, 0, where); }

/* ==== bonds ======================================================================= */

/* Bonds every listed pair in its present position: rest length = present
   distance, reference angles from the present rotations, all intact. Writes
   nothing unless every bond can be set (indices in range, distinct disks a
   finite, non-zero distance apart). */
DEM_FN int dem_bonds_init(dem_system *s) {
    int k, st = dem__check_views(s);
    if (st) return st;
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx, dy, d2;
        if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n || a == c) return DEM_ERR_BAD_BOND;
        dx = (double)s->p.x[c] - (double)s->p.x[a];
        dy = (double)s->p.y[c] - (double)s->p.y[a];
        d2 = dx * dx + dy * dy;
        if (!(d2 > 0) || !dem__finite(d2) || !(sqrt(d2) <= dem__real_max())) return DEM_ERR_BAD_BOND;
    }
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx = (double)s->p.x[c] - (double)s->p.x[a], dy = (double)s->p.y[c] - (double)s->p.y[a];
        double phi = atan2(dy, dx);
        s->b.rest[k] = (dem_real)sqrt(dx * dx + dy * dy);
        s->b.ai[k] = (dem_real)((double)s->p.theta[a] - phi);
        s->b.aj[k] = (dem_real)((double)s->p.theta[c] - phi);
        s->b.broken[k] = 0;
    }
    return DEM_OK;
}

/* x wrapped to [-pi, pi): remainder(x, 2 pi) but for ties, at a fraction of its cost. */
DEM_FN double dem__wrap(double x) { return x - DEM__TWO_PI * floor(x / DEM__TWO_PI + 0.5); }
/* The same, but only when x has left [-pi, pi] (the tracked angles are continuous). */
DEM_FN double dem__wrap_rare(double x) { return x > DEM__PI || x < -DEM__PI ? dem__wrap(x) : x; }

/* Whether bonds need their angles: a central bond (ks = kb = 0) has no
   shear or bending term, so its step skips the angles altogether. */
DEM_FN int dem__bonds_angular(const dem_params *q) { return q->bond_ks != 0 || q->bond_kb != 0; }

/* A bond's ends and stretch. */
typedef struct dem__bond_geo {
    int a, c;
    double ri, rj, dx, dy, d, stretch;
} dem__bond_geo;

DEM_FN void dem__bond_geo_of(const dem_system *s, int k, int a, int c, dem__bond_geo *g) {
    const dem_particles *p = &s->p;
    g->a = a; g->c = c;
    g->ri = (double)p->radius[a]; g->rj = (double)p->radius[c];
    g->dx = (double)p->x[c] - (double)p->x[a]; g->dy = (double)p->y[c] - (double)p->y[a];
    g->d = sqrt(g->dx * g->dx + g->dy * g->dy);
    g->stretch = g->d - (double)s->b.rest[k];
}

/* The shear displacement and bend from the exact bond angle (atan2). */
DEM_FN void dem__bond_angles_exact(const dem_system *s, int k, const dem__bond_geo *g, double *sh, double *bend) {
    double phi = atan2(g->dy, g->dx);
    double al_i = dem__wrap((double)s->p.theta[g->a] - phi - (double)s->b.ai[k]);
    double al_j = dem__wrap((double)s->p.theta[g->c] - phi - (double)s->b.aj[k]);
    *sh = g->ri * al_i + g->rj * al_j;
    *bend = dem__wrap(al_j - al_i);
}

/* The angle turned since the last evaluation, from the cross and dot
   products of the last and the present unit directions (sin, cos): asin(sin)
   by its series while |sin| < 1e-2 (the s^9 term is below 4e-20: exact to
   rounding; a disk moves far less than that in a stable step). *series = 0
   when the series does not apply (then the caller takes atan2(sn, cs)). */
DEM_FN double dem__turn_series(double sn, double cs, int *series) {
    double s2 = sn * sn;
    *series = (cs > 0) & (sn < 1e-2) & (sn > -1e-2);
    return sn * (1 + s2 * (1.0 / 6 + s2 * (3.0 / 40 + s2 * (5.0 / 112))));
}

/* The same from the bond's angle tracked without atan2 (the stepping path
   of double builds): phi advances by the turn since the last evaluation
   (dem__turn_series, else atan2). phi is continuous (not wrapped), so
   alpha = theta - phi - a0 is wrapped only when it leaves [-pi, pi]. Equals
   the exact angles to rounding (tests). */
DEM_FN void dem__bond_angles_tracked(const dem_system *s, const dem__work *wk, int k, const dem__bond_geo *g,
                                     double nx, double ny, double *sh, double *bend) {
    double ux = (double)wk->bux[k], uy = (double)wk->buy[k], sn = ux * ny - uy * nx, cs = ux * nx + uy * ny;
    double dphi, phi, al_i, al_j;
    int series;
    dphi = dem__turn_series(sn, cs, &series);
    if (!series) dphi = atan2(sn, cs);
    phi = (double)wk->bphi[k] + dphi;
    wk->bphi[k] = (dem_real)phi; wk->bux[k] = (dem_real)nx; wk->buy[k] = (dem_real)ny;
    al_i = dem__wrap_rare((double)s->p.theta[g->a] - phi - (double)s->b.ai[k]);
    al_j = dem__wrap_rare((double)s->p.theta[g->c] - phi - (double)s->b.aj[k]);
    *sh = g->ri * al_i + g->rj * al_j;
    *bend = dem__wrap_rare(al_j - al_i);
}

/* Starts every bond's tracked angle at its exact value (dem_prepare); the
   padding to whole blocks as a bond along x. */
DEM_FN void dem__bond_track_init(const dem_system *s, const dem__work *wk) {
    const dem_particles *p = &s->p;
    int k;
    for (k = s->b.n; k % DEM__BOND_BLOCK != 0; ++k) { wk->bphi[k] = 0; wk->bux[k] = 1; wk->buy[k] = 0; }
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        double dx = (double)p->x[c] - (double)p->x[a], dy = (double)p->y[c] - (double)p->y[a];
        double d = sqrt(dx * dx + dy * dy);
        wk->bphi[k] = (dem_real)atan2(dy, dx);
        wk->bux[k] = (dem_real)(d > 0 ? dx / d : 1);
        wk->buy[k] = (dem_real)(d > 0 ? dy / d : 0);
    }
}

/* What a bond does: tension fn, shear force fs (on j along t), moment m;
   the force on disk j (on i the opposite) and the torques on i and j; the
   stresses the breaking test compares. */
typedef struct dem__bond_force {
    double fn, fs, m, fjx, fjy, tqi, tqj, sigma, tau;
} dem__bond_force;

/* The bond law, the one evaluation of it that every caller uses, on plain
   numbers: from the stretch, the shear displacement sh and the bend, with the
   reciprocals of the distance (inv_d, 0 when d = 0) and of the section's
   half-width (inv_rb), along the unit vector (nx, ny):
     F_n = kn stretch, F_s = ks sh (r_i + r_j) / d, M = kb bend,
     sigma = F_n / (2 R_b) + 1.5 |M| / R_b^2   (= F_n / A + |M| R_b / I),
     tau = |F_s| / (2 R_b),
   force on j -F_n n + F_s t, torques -ks sh r_i + M on i, -ks sh r_j - M on j.
   Reciprocals, because the stepping kernel evaluates it for a block of bonds
   at once: one division of d serves n and F_s, and none is left in the law. */
DEM_FN void dem__bond_law(const dem_params *q, double ri, double rj, double stretch, double sh, double bend,
                          double nx, double ny, double inv_d, double inv_rb, dem__bond_force *o) {
    double ks_sh = -q->bond_ks * sh;
    o->fn = q->bond_kn * stretch;
    o->fs = q->bond_ks * sh * (ri + rj) * inv_d;
    o->m = q->bond_kb * bend;
    o->fjx = -o->fn * nx - o->fs * ny;
    o->fjy = -o->fn * ny + o->fs * nx;
    o->tqi = ks_sh * ri + o->m;
    o->tqj = ks_sh * rj - o->m;
    o->sigma = inv_rb * (0.5 * o->fn + 1.5 * fabs(o->m) * inv_rb);
    o->tau = 0.5 * fabs(o->fs) * inv_rb;
}

/* Bond k between disks a and c, on its own: with wk, the tracked angles (the
   stepping path of double builds; advances the tracked state), else the
   exact ones (the read-back, and the stepping of float builds). o (if not
   NULL) receives the read-back: direction, springs, stresses, energy. */
DEM_FN void dem__bond_eval(const dem_system *s, const dem__work *wk, int k, int a, int c, dem__bond_force *f,
                           dem_bond_state *o) {
    const dem_params *q = &s->prm;
    dem__bond_geo g;
    double sh = 0, bend = 0, nx = 1, ny = 0, inv_d = 0, inv_rb;
    dem__bond_geo_of(s, k, a, c, &g);
    inv_rb = 1 / (q->bond_lambda * (g.ri < g.rj ? g.ri : g.rj));
    if (g.d > 0) { inv_d = 1 / g.d; nx = g.dx * inv_d; ny = g.dy * inv_d; }
    if (dem__bonds_angular(q)) {
        if (wk) dem__bond_angles_tracked(s, wk, k, &g, nx, ny, &sh, &bend);
        else dem__bond_angles_exact(s, k, &g, &sh, &bend);
    }
    dem__bond_law(q, g.ri, g.rj, g.stretch, sh, bend, nx, ny, inv_d, inv_rb, f);
    if (!o) return;
    o->nx = nx; o->ny = ny; o->d = g.d;
    o->fn = f->fn; o->fs = f->fs; o->m = f->m;
    o->s_shear = sh; o->bend = bend;
    o->sigma = f->sigma; o->tau = f->tau;
    o->energy = 0.5 * (q->bond_kn * g.stretch * g.stretch + q->bond_ks * sh * sh + q->bond_kb * bend * bend);
}

/* ==== the critical step ============================================================= */

/* The stiffest spring, k of the critical step. */
DEM_FN double dem__stiffest(const dem_params *q) {
    double k = q->contact_kn;
    if (q->contact_kt > k) k = q->contact_kt;
    if (q->bond_kn > k) k = q->bond_kn;
    if (q->bond_ks > k) k = q->bond_ks;
    return k;
}

/* The pass of dem_critical_dt for stiffnesses k and kb (refusing the sizes
   it divides by when they are not positive and finite, and a limit that
   underflows to 0); *out is written only on DEM_OK. */
DEM_FN int dem__critical_dt(const dem_system *s, double k, double kb, double *out) {
    const dem_particles *p = &s->p;
    double dt = HUGE_VAL;
    int i;
    for (i = 0; i < p->n; ++i) {
        double r = (double)p->radius[i], m = (double)p->mass[i], in = (double)p->inertia[i], a, b;
        if (!(r > 0) || !(m > 0) || !(in > 0) || !dem__finite(r) || !dem__finite(m) || !dem__finite(in))
            return DEM_ERR_BAD_PARTICLE;
        if (!(k > 0) && !(kb > 0)) continue;
        a = k > 0 ? sqrt(m / k) : HUGE_VAL;
        b = sqrt(in / (k * r * r + kb));
        if (a < dt) dt = a;
        if (b < dt) dt = b;
    }
    if (!(dt > 0)) return DEM_ERR_NO_STABLE_STEP;
    *out = dt;
    return DEM_OK;
}

/* Critical time step estimate, s (see THE CRITICAL STEP): HUGE_VAL with no
   disks or no stiffness (no spring, no limit). Statuses: the views', the
   parameters', DEM_ERR_BAD_PARTICLE and DEM_ERR_NO_STABLE_STEP (the limit
   underflows to 0); *dt is written only on DEM_OK. */
DEM_FN int dem_critical_dt(const dem_system *s, double *dt) {
    int st = dem__check_views(s);
    if (st) return st;
    if (!dt) return DEM_ERR_INVALID_ARGUMENT;
    if ((st = dem__check_params(&s->prm)) != DEM_OK) return st;
    return dem__critical_dt(s, dem__stiffest(&s->prm), s->prm.bond_kb, dt);
}

/* ==== the Verlet list ================================================================ */

/* The grid: gnx x gny cells of side h from (xmin, ymin) over the whole
   sample; a sub-domain keeps the window of nx x ny of them from cell (ox, oy)
   that holds its disks (the whole grid otherwise: ox = oy = 0). */
typedef struct dem__grid {
    double xmin, ymin, h;
    int nx, ny, ox, oy, gnx, gny;
} dem__grid;

/* The bounding box of the system's disks as -x_min, x_max, -y_min, y_max,
   r_max (0 for none); DEM_ERR_BAD_STATE for a position that is not finite. */
DEM_FN int dem__box(const dem_system *s, double *box) {
    const dem_particles *p = &s->p;
    int i;
    box[0] = box[1] = box[2] = box[3] = box[4] = 0;
    for (i = 0; i < p->n; ++i) {
        double x = (double)p->x[i], y = (double)p->y[i];
        if (!dem__finite(x) || !dem__finite(y)) return DEM_ERR_BAD_STATE;
        if (i == 0 || -x > box[0]) box[0] = -x;
        if (i == 0 || x > box[1]) box[1] = x;
        if (i == 0 || -y > box[2]) box[2] = -y;
        if (i == 0 || y > box[3]) box[3] = y;
        if ((double)p->radius[i] > box[4]) box[4] = (double)p->radius[i];
    }
    return DEM_OK;
}

/* The cell of (x, y), clamped to the whole grid, in the window. */
DEM_FN void dem__cell(const dem__grid *g, double x, double y, int *cx, int *cy) {
    *cx = (int)((x - g->xmin) / g->h);
    *cy = (int)((y - g->ymin) / g->h);
    if (*cx >= g->gnx) *cx = g->gnx - 1;
    if (*cy >= g->gny) *cy = g->gny - 1;
    *cx -= g->ox;
    *cy -= g->oy;
}

/* A sub-domain's window: the cells that hold its disks, within ncells_max
   (else DEM_ERR_CAPACITY); DEM_ERR_BAD_STATE for a disk outside the frame
   s.dom.box. */
DEM_FN int dem__grid_window(const dem_system *s, size_t ncells_max, dem__grid *g) {
    int i, cx, cy, lo_x = 0, hi_x = 0, lo_y = 0, hi_y = 0;
    for (i = 0; i < s->p.n; ++i) {
        double x = (double)s->p.x[i], y = (double)s->p.y[i];
        if (!(x >= g->xmin && y >= g->ymin && x <= s->dom.box[1] && y <= s->dom.box[3])) return DEM_ERR_BAD_STATE;
        dem__cell(g, x, y, &cx, &cy);
        if (i == 0 || cx < lo_x) lo_x = cx;
        if (i == 0 || cx > hi_x) hi_x = cx;
        if (i == 0 || cy < lo_y) lo_y = cy;
        if (i == 0 || cy > hi_y) hi_y = cy;
    }
    if ((double)(hi_x - lo_x + 1) * (double)(hi_y - lo_y + 1) > (double)ncells_max) return DEM_ERR_CAPACITY;
    g->ox = lo_x; g->oy = lo_y; g->nx = hi_x - lo_x + 1; g->ny = hi_y - lo_y + 1;
    return DEM_OK;
}

/* Cells of side h >= 2 r_max + skin over the bounding box (a sub-domain's:
   the whole sample's, s.dom.box), at most ncells_max of them (the whole
   sample's count for a sub-domain; h grows by 1.5 until they fit: this
   always ends, the extent being finite). DEM_ERR_BAD_STATE for a position,
   or a box width or height, that is not finite. */
DEM_FN int dem__grid_of(const dem_system *s, size_t ncells_max, dem__grid *g) {
    double b[5], xmin, xmax, ymin, ymax, rmax, h, cells = (double)ncells_max;
    int st, i, dom = s->dom.n_total > 0;
    if ((st = dem__box(s, b)) != DEM_OK) return st;
    if (dom) {
        for (i = 0; i < 5; ++i) b[i] = s->dom.box[i];
        cells = (double)dem__cells_max(s->dom.n_total < INT_MAX ? (int)s->dom.n_total : INT_MAX);
    }
    xmin = -b[0]; xmax = b[1]; ymin = -b[2]; ymax = b[3]; rmax = b[4];
    if (!dem__finite(xmax - xmin) || !dem__finite(ymax - ymin) || !dem__finite(rmax)) return DEM_ERR_BAD_STATE;
    h = 2 * rmax + s->prm.skin;
    for (;;) {
        double fx = floor((xmax - xmin) / h) + 1, fy = floor((ymax - ymin) / h) + 1;
        if (fx * fy <= cells) { g->nx = (int)fx; g->ny = (int)fy; break; }
        h *= 1.5;
    }
    g->xmin = xmin; g->ymin = ymin; g->h = h;
    g->gnx = g->nx; g->gny = g->ny; g->ox = g->oy = 0;
    return dom ? dem__grid_window(s, ncells_max, g) : DEM_OK;
}

/* The disks of each cell, by a counting sort. */
DEM_FN void dem__grid_fill(const dem_system *s, const dem__grid *g, const dem__work *wk) {
    const dem_particles *p = &s->p;
    int i, k, cx, cy, ncell = g->nx * g->ny;
    memset(wk->cell_start, 0, sizeof(int) * ((size_t)ncell + 1));
    for (i = 0; i < p->n; ++i) {
        dem__cell(g, (double)p->x[i], (double)p->y[i], &cx, &cy);
        wk->cell_start[cy * g->nx + cx + 1]++;
    }
    for (k = 0; k < ncell; ++k) wk->cell_start[k + 1] += wk->cell_start[k];
    for (i = 0; i < p->n; ++i) { /* cell_start runs ahead; shifted back below */
        dem__cell(g, (double)p->x[i], (double)p->y[i], &cx, &cy);
        wk->cell_list[wk->cell_start[cy * g->nx + cx]++] = i;
    }
    for (k = ncell; k > 0; --k) wk->cell_start[k] = wk->cell_start[k - 1];
    wk->cell_start[0] = 0;
}

/* The bonds of each disk (DEM_ERR_BAD_BOND, before writing out of range,
   for an index that is not a disk's). */
DEM_FN int dem__bond_index(const dem_system *s, const dem__work *wk) {
    int n = s->p.n, i, k;
    memset(wk->bond_start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], c = s->b.j[k];
        if (a < 0 || a >= n || c < 0 || c >= n) return DEM_ERR_BAD_BOND;
        wk->bond_start[a + 1]++;
        wk->bond_start[c + 1]++;
    }
    for (i = 0; i < n; ++i) wk->bond_start[i + 1] += wk->bond_start[i];
    for (k = 0; k < s->b.n; ++k) {
        wk->bond_adj[wk->bond_start[s->b.i[k]]++] = k;
        wk->bond_adj[wk->bond_start[s->b.j[k]]++] = k;
    }
    for (i = n; i > 0; --i) wk->bond_start[i] = wk->bond_start[i - 1];
    wk->bond_start[0] = 0;
    return DEM_OK;
}

/* The index of the old list (grouped by i in increasing order), to carry
   each pair's tangential spring; DEM_ERR_NOT_PREPARED for an entry that is
   not a disk's. */
DEM_FN int dem__old_index(const dem_system *s, const dem__work *wk) {
    int n = s->p.n, i, k;
    memset(wk->old_start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->c.n; ++k) {
        if (s->c.i[k] < 0 || s->c.i[k] >= n) return DEM_ERR_NOT_PREPARED;
        wk->old_start[s->c.i[k] + 1]++;
    }
    for (i = 0; i < n; ++i) wk->old_start[i + 1] += wk->old_start[i];
    return DEM_OK;
}

/* The entries of disk i in the list under construction, from *m on: every
   disk j > i closer than r_i + r_j + skin (in the grid's visiting order) and
   every wall closer than r_i + skin, each with the bond of the pair (an
   intact one if there is one) and the tangential spring it had in the old
   list. With write = 0 they are only counted; with write = 1,
   DEM_ERR_CAPACITY when they would pass c.cap. */
DEM_FN int dem__scan_disk(const dem_system *s, const dem__work *wk, const dem__grid *g, int i, int write, int *m) {
    const dem_particles *p = &s->p;
    double xi = (double)p->x[i], yi = (double)p->y[i], ri = (double)p->radius[i], skin = s->prm.skin;
    int ccx, ccy, ax, ay, e, w, o;
    dem__cell(g, xi, yi, &ccx, &ccy);
    for (ay = ccy - 1; ay <= ccy + 1; ++ay) {
        if (ay < 0 || ay >= g->ny) continue;
        for (ax = ccx - 1; ax <= ccx + 1; ++ax) {
            int cell = ay * g->nx + ax;
            if (ax < 0 || ax >= g->nx) continue;
            for (e = wk->cell_start[cell]; e < wk->cell_start[cell + 1]; ++e) {
                int j = wk->cell_list[e], bb = -1;
                double dx, dy, cut;
                dem_real ut = 0;
                if (j <= i) continue;
                dx = (double)p->x[j] - xi; dy = (double)p->y[j] - yi;
                cut = ri + (double)p->radius[j] + skin;
                if (dx * dx + dy * dy >= cut * cut) continue;
                if (!write) { ++*m; continue; }
                if (*m >= s->c.cap) return DEM_ERR_CAPACITY;
                for (o = wk->bond_start[i]; o < wk->bond_start[i + 1]; ++o) {
                    int bq = wk->bond_adj[o];
                    if ((s->b.i[bq] == i ? s->b.j[bq] : s->b.i[bq]) == j) { bb = bq; if (!s->b.broken[bq]) break; }
                }
                for (o = wk->old_start[i]; o < wk->old_start[i + 1]; ++o)
                    if (s->c.j[o] == j) { ut = s->c.ut[o]; break; }
                wk->ni[*m] = i; wk->nj[*m] = j; wk->nbond[*m] = bb; wk->nut[*m] = ut; ++*m;
            }
        }
    }
    for (w = 0; w < s->w.n; ++w) {
        double gap = (xi - (double)s->w.px[w]) * (double)s->w.nx[w] + (yi - (double)s->w.py[w]) * (double)s->w.ny[w];
        dem_real ut = 0;
        if (gap >= ri + skin) continue;
        if (!write) { ++*m; continue; }
        if (*m >= s->c.cap) return DEM_ERR_CAPACITY;
        for (o = wk->old_start[i]; o < wk->old_start[i + 1]; ++o)
            if (s->c.j[o] == -1 - w) { ut = s->c.ut[o]; break; }
        wk->ni[*m] = i; wk->nj[*m] = -1 - w; wk->nbond[*m] = -1; wk->nut[*m] = ut; ++*m;
    }
    return DEM_OK;
}

/* The list under construction, disk by disk; *m its length. On threads,
   each disk's entries are counted, placed by a prefix sum and then written
   where the one-thread scan would write them: the same list. */
DEM_FN int dem__scan(const dem_system *s, const dem__work *wk, const dem__grid *g, int *m) {
    int n = s->p.n, i, st = DEM_OK;
#if DEM__THREADS
    long long total = 0;
    DEM__OMP(omp parallel for schedule(static) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) {
        int count = 0;
        dem__scan_disk(s, wk, g, i, 0, &count);
        wk->scan_start[i + 1] = count;
    }
    wk->scan_start[0] = 0;
    for (i = 0; i < n; ++i) {
        total += wk->scan_start[i + 1];
        if (total > s->c.cap) return DEM_ERR_CAPACITY;
        wk->scan_start[i + 1] = (int)total;
    }
    DEM__OMP(omp parallel for schedule(static) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) {
        int at = wk->scan_start[i];
        dem__scan_disk(s, wk, g, i, 1, &at);
    }
    *m = (int)total;
#else
    *m = 0;
    for (i = 0; i < n && st == DEM_OK; ++i) st = dem__scan_disk(s, wk, g, i, 1, m);
#endif
    return st;
}

#if DEM__THREADS
/* Who owns what for the threaded force pass (see THREADS AND SPEED), from the bonds
   and the committed list: each disk's bonds in ascending order (with the
   side it is on), its entries as first disk (a range: the list is grouped
   by first disk), its entries as second disk, and each wall's entries, all
   ascending, by counting sorts. */
DEM_FN void dem__own_build(const dem_system *s, const dem__work *wk) {
    int n = s->p.n, nw = s->w.n, k, i, *put;
    int *st = wk->own_start, *sec = wk->own_second, *ws = wk->wall_start;
    memset(st, 0, sizeof(int) * ((size_t)n + 1));
    memset(sec, 0, sizeof(int) * ((size_t)n + 1));
    memset(ws, 0, sizeof(int) * ((size_t)nw + 1));
    for (k = 0; k < s->b.n; ++k) { st[s->b.i[k] + 1]++; st[s->b.j[k] + 1]++; }
    for (k = 0; k < s->c.n; ++k) {
        if (s->c.j[k] >= 0) sec[s->c.j[k] + 1]++;
        else ws[-s->c.j[k]]++;
    }
    for (i = 0; i < n; ++i) { st[i + 1] += st[i]; sec[i + 1] += sec[i]; }
    for (k = 0; k < nw; ++k) ws[k + 1] += ws[k];
    /* the placing runs ahead in the scratch of a rebuild, cell_list and bond_start */
    put = wk->scan_start;
    memcpy(put, st, sizeof(int) * (size_t)n);
    for (k = 0; k < s->b.n; ++k) {
        wk->own_bond[put[s->b.i[k]]++] = 2 * k;
        wk->own_bond[put[s->b.j[k]]++] = 2 * k + 1;
    }
    memcpy(put, sec, sizeof(int) * (size_t)n);
    for (k = 0; k < s->c.n; ++k)
        if (s->c.j[k] >= 0) wk->own_entry[put[s->c.j[k]]++] = k;
    memcpy(put, ws, sizeof(int) * (size_t)nw);
    for (k = 0; k < s->c.n; ++k)
        if (s->c.j[k] < 0) wk->wall_entry[put[-1 - s->c.j[k]]++] = k;
}
#endif

/* Rebuilds the list at the present positions, carrying every tangential
   spring of a pair that stays listed. On a failure (DEM_ERR_CAPACITY,
   DEM_ERR_BAD_STATE, DEM_ERR_BAD_BOND, DEM_ERR_NOT_PREPARED) nothing but
   scratch changes. */
DEM_FN int dem__rebuild(dem_system *s, const dem__work *wk) {
    const dem_particles *p = &s->p;
    dem__grid g;
    int n = p->n, i, k, m = 0, st;
    if ((st = dem__grid_of(s, wk->ncells_max, &g)) != DEM_OK) return st;
    dem__grid_fill(s, &g, wk);
    if ((st = dem__bond_index(s, wk)) != DEM_OK) return st;
    if ((st = dem__old_index(s, wk)) != DEM_OK) return st;
    if ((st = dem__scan(s, wk, &g, &m)) != DEM_OK) return st;
    /* commit */
    s->c.n = m;
    memcpy(s->c.i, wk->ni, sizeof(int) * (size_t)m);
    memcpy(s->c.j, wk->nj, sizeof(int) * (size_t)m);
    memcpy(s->c.bond, wk->nbond, sizeof(int) * (size_t)m);
    memcpy(s->c.ut, wk->nut, sizeof(dem_real) * (size_t)m);
    for (i = 0; i < n; ++i) { wk->xref[i] = p->x[i]; wk->yref[i] = p->y[i]; }
    for (k = 0; k < s->w.n; ++k) { wk->wref[2 * k] = s->w.px[k]; wk->wref[2 * k + 1] = s->w.py[k]; }
#if DEM__THREADS
    memcpy(wk->own_first, wk->scan_start, sizeof(int) * ((size_t)n + 1));
    dem__own_build(s, wk);
#endif
    s->rebuilds++;
    return DEM_OK;
}

/* ==== forces ============================================================================ */

DEM_FN double dem__zeta(double e) {
    double l = log(e);
    return e >= 1 ? 0 : -l / sqrt(DEM__PI * DEM__PI + l * l);
}

/* The contact law, on plain numbers (shared by disk-disk and disk-wall
   contacts, in the manner of LAMMPS' granular sub-models): overlap ov > 0,
   the contact points' relative normal and tangential speeds vn, vt, the
   effective mass and the friction coefficient; *ut the tangential spring,
   in before the step and out after it. Returns the normal force (>= 0);
   *ft the tangential force. */
DEM_FN double dem__contact_law(double ov, double vn, double vt, double meff, double mu, double kn, double kt,
                               double zeta, double dt, double *ut, double *ft) {
    double fn = zeta > 0 ? kn * ov - 2 * zeta * sqrt(meff * kn) * vn : kn * ov;
    if (fn < 0) fn = 0;
    *ft = 0;
    if (mu > 0 && kt > 0) { /* friction off: no tangential spring to keep */
        double u = *ut + vt * dt, f = -kt * u, lim = mu * fn;
        if (fabs(f) > lim) { /* slip: the spring is cut back to the Coulomb limit */
            f = f > 0 ? lim : -lim;
            u = -f / kt;
        }
        *ut = u;
        *ft = f;
    } else {
        *ut = 0;
    }
    return fn;
}

/* A contact's geometry and kinematics: overlap, normal n from the first
   body to the second, tangent t = (-n_y, n_x), relative velocity of the
   contact points along n and t, effective mass, friction, radii. */
typedef struct dem__touch {
    double ov, nx, ny, tx, ty, vn, vt, meff, mu, rmin, ri, rj;
} dem__touch;

/* Disks a and c; 0 when they do not overlap. */
DEM_FN int dem__pair_touch(const dem_system *s, int a, int c, int rot, dem__touch *t) {
    const dem_particles *p = &s->p;
    double dx, dy, d, spin, vrx, vry;
    t->ri = (double)p->radius[a]; t->rj = (double)p->radius[c];
    dx = (double)p->x[c] - (double)p->x[a]; dy = (double)p->y[c] - (double)p->y[a];
    d = sqrt(dx * dx + dy * dy);
    t->ov = t->ri + t->rj - d;
    if (t->ov <= 0) return 0;
    if (d > 0) { t->nx = dx / d; t->ny = dy / d; } else { t->nx = 1; t->ny = 0; }
    t->tx = -t->ny; t->ty = t->nx;
    spin = rot ? (double)p->omega[a] * t->ri + (double)p->omega[c] * t->rj : 0;
    vrx = (double)(p->vx[c] - p->vx[a]) - (rot ? spin * t->tx : 0);
    vry = (double)(p->vy[c] - p->vy[a]) - (rot ? spin * t->ty : 0);
    t->vn = vrx * t->nx + vry * t->ny;
    t->vt = vrx * t->tx + vry * t->ty;
    t->meff = (double)p->mass[a] * (double)p->mass[c] / ((double)p->mass[a] + (double)p->mass[c]);
    t->mu = s->prm.friction;
    t->rmin = t->ri < t->rj ? t->ri : t->rj;
    return 1;
}

/* Disk a and wall w (the wall the second body, n into the wall); 0 when apart. */
DEM_FN int dem__wall_touch(const dem_system *s, int a, int w, int rot, dem__touch *t) {
    const dem_particles *p = &s->p;
    const dem_walls *wl = &s->w;
    double gap, vrx, vry;
    t->ri = (double)p->radius[a];
    gap = ((double)p->x[a] - (double)wl->px[w]) * (double)wl->nx[w] +
          ((double)p->y[a] - (double)wl->py[w]) * (double)wl->ny[w];
    t->ov = t->ri - gap;
    if (t->ov <= 0) return 0;
    t->nx = -(double)wl->nx[w]; t->ny = -(double)wl->ny[w];
    t->tx = -t->ny; t->ty = t->nx;
    vrx = (double)(wl->vx[w] - p->vx[a]) - (rot ? (double)p->omega[a] * t->ri * t->tx : 0);
    vry = (double)(wl->vy[w] - p->vy[a]) - (rot ? (double)p->omega[a] * t->ri * t->ty : 0);
    t->vn = vrx * t->nx + vry * t->ny;
    t->vt = vrx * t->tx + vry * t->ty;
    t->meff = (double)p->mass[a];
    t->mu = s->prm.wall_friction;
    t->rj = 0;
    t->rmin = t->ri;
    return 1;
}

/* Gravity and the external force and torque of disk i. */
DEM_FN void dem__body_force(dem_particles *p, const dem_params *q, int i) {
    p->fx[i] = (dem_real)((double)p->mass[i] * q->gravity_x + (p->fx_ext ? (double)p->fx_ext[i] : 0.0));
    p->fy[i] = (dem_real)((double)p->mass[i] * q->gravity_y + (p->fy_ext ? (double)p->fy_ext[i] : 0.0));
    p->torque[i] = q->rotation && p->torque_ext ? p->torque_ext[i] : 0;
}

/* The walls' read-back cleared. */
DEM_FN void dem__wall_forces_clear(dem_walls *w) {
    int k;
    for (k = 0; k < w->n; ++k) { w->fx[k] = 0; w->fy[k] = 0; }
}

/* Every disk's body force (a step sets them in its drift instead). */
DEM_FN void dem__body_forces(dem_system *s) {
    int i, n = s->p.n;
    DEM__OMP(omp parallel for schedule(static) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) dem__body_force(&s->p, &s->prm, i);
    dem__wall_forces_clear(&s->w);
}

/* ---- the bonds of a step ----------------------------------------------------

   Double builds evaluate the bonds a block of DEM__BOND_BLOCK at a time: a
   gather copies each bond's inputs into lanes (arrays of double; the square
   root is taken there, as a sqrt that may set errno does not vectorise),
   three loops without branches evaluate the frame, the tracked angle and the
   bond law on every lane (the compiler vectorises them; dem__bond_lanes_eval,
   and its AVX2 copy where the processor has AVX2), and the bonds are
   then applied one by one in their order, so that every disk sums its forces
   in the order of a bond-by-bond loop and the results are that loop's to the
   bit. A lane the block cannot take as the bond-by-bond evaluation would (a
   turn beyond the series, an angle to wrap, d = 0, anything not finite) is
   flagged slow and evaluated on its own (dem__bond_eval). Float builds with
   angular bonds evaluate each bond on its own, with atan2. */

/* what a lane holds */
enum { DEM__LANE_BOND = 0, DEM__LANE_IDLE = 1, DEM__LANE_BAD = 2 };

typedef struct dem__bond_lanes {
    /* in: the ends and what the lane holds, i -> j, its length, radii,
       rotations, and 1 where the bond is evaluated */
    int a[DEM__BOND_BLOCK], c[DEM__BOND_BLOCK], what[DEM__BOND_BLOCK];
    double dx[DEM__BOND_BLOCK], dy[DEM__BOND_BLOCK], d[DEM__BOND_BLOCK];
    double ri[DEM__BOND_BLOCK], rj[DEM__BOND_BLOCK], ti[DEM__BOND_BLOCK], tj[DEM__BOND_BLOCK];
    double live[DEM__BOND_BLOCK];
    /* in, per bond: the rest length, reference angles and strength factor,
       read where they are (a whole block of the bonds' own arrays) or from
       the copies below (the last, partial block; no strength factors) */
    const dem_real *rest, *ai, *aj, *factor;
    dem_real own_rest[DEM__BOND_BLOCK], own_ai[DEM__BOND_BLOCK], own_aj[DEM__BOND_BLOCK];
    dem_real own_factor[DEM__BOND_BLOCK], ones[DEM__BOND_BLOCK]; /* ones: set by dem__bond_lanes_init */
    /* between the loops: the stretch, the reciprocals, the unit
       vector, the shear displacement and bend (0 for central bonds), the
       tracked state to write back */
    double stretch[DEM__BOND_BLOCK], inv_d[DEM__BOND_BLOCK], inv_rb[DEM__BOND_BLOCK], nx[DEM__BOND_BLOCK], ny[DEM__BOND_BLOCK];
    double sh[DEM__BOND_BLOCK], bend[DEM__BOND_BLOCK];
    double phi[DEM__BOND_BLOCK], ux[DEM__BOND_BLOCK], uy[DEM__BOND_BLOCK];
    /* out: the force on j, the torques, 1 for a slow lane, 1 for a lane to
       look at twice (slow, or the bond breaks) */
    double fjx[DEM__BOND_BLOCK], fjy[DEM__BOND_BLOCK], tqi[DEM__BOND_BLOCK], tqj[DEM__BOND_BLOCK];
    double slow[DEM__BOND_BLOCK], special[DEM__BOND_BLOCK];
} dem__bond_lanes;

/* What the bond pass counts and reports, and the disk whose force and
   torque it holds in registers: bonds are listed mostly by their first disk,
   so consecutive bonds share it, and summing into memory would chain each
   bond to the last through a store and a load of the same element. */
typedef struct dem__bond_tally {
    int listed, st, breaks;
    int held;                  /* the disk held, -1: none */
    dem_real hx, hy, ht;       /* its force and torque so far */
} dem__bond_tally;

/* What bond k is in this step: evaluated (intact, between disks), idle
   (broken) or bad (an end is not a disk: skipped, reported). */
DEM_FN int dem__bond_what(const dem_system *s, int k) {
    int a = s->b.i[k], c = s->b.j[k], n = s->p.n;
    if (s->b.broken[k]) return DEM__LANE_IDLE;
    if (a < 0 || a >= n || c < 0 || c >= n) return DEM__LANE_BAD;
    return DEM__LANE_BOND;
}

/* Lane l as a unit bond along x, which is not applied (its results are
   never used). */
DEM_FN void dem__bond_lane_idle(dem__bond_lanes *L, int l, int what) {
    L->what[l] = what; L->a[l] = 0; L->c[l] = 0;
    L->dx[l] = 1; L->dy[l] = 0; L->ri[l] = 1; L->rj[l] = 1;
    L->ti[l] = 0; L->tj[l] = 0; L->live[l] = 0;
    L->sh[l] = 0; L->bend[l] = 0;
}

/* Two square roots into r[0], r[1]. sqrt() may set errno, which keeps
   compilers from vectorising it; SSE2 takes both roots by one instruction
   (the same correctly rounded roots). */
DEM_FN void dem__sqrt2(double u, double v, double *r) {
#if DEM__SSE2
    _mm_storeu_pd(r, _mm_sqrt_pd(_mm_set_pd(v, u)));
#else
    r[0] = sqrt(u); r[1] = sqrt(v);
#endif
}

/* Lanes ready for any number of blocks. */
DEM_FN void dem__bond_lanes_init(dem__bond_lanes *L) {
    int l;
    for (l = 0; l < DEM__BOND_BLOCK; ++l) L->ones[l] = 1;
}

/* The block's rest lengths, reference angles and strength factors: the
   bonds' own arrays for a whole block, else copies padded as a unit bond
   along x; ones when the bonds have no strength factors. */
DEM_FN void dem__bond_lanes_per_bond(const dem_bonds *b, int k0, int nk, dem__bond_lanes *L) {
    int l, whole = nk == DEM__BOND_BLOCK;
    if (whole) {
        L->rest = b->rest + k0; L->ai = b->ai + k0; L->aj = b->aj + k0;
    } else {
        for (l = 0; l < DEM__BOND_BLOCK; ++l) {
            L->own_rest[l] = l < nk ? b->rest[k0 + l] : 1;
            L->own_ai[l] = l < nk ? b->ai[k0 + l] : 0;
            L->own_aj[l] = l < nk ? b->aj[k0 + l] : 0;
        }
        L->rest = L->own_rest; L->ai = L->own_ai; L->aj = L->own_aj;
    }
    if (!b->strength) {
        L->factor = L->ones;
    } else if (whole) {
        L->factor = b->strength + k0;
    } else {
        for (l = 0; l < DEM__BOND_BLOCK; ++l) L->own_factor[l] = l < nk ? b->strength[k0 + l] : 1;
        L->factor = L->own_factor;
    }
}

/* Bonds k0 .. k0 + nk - 1 into the lanes (nk <= DEM__BOND_BLOCK; the rest
   idle), with their distances: the roots are taken two lanes at a time
   inside this loop, so that they overlap with its loads. The arrays are
   read through locals: a store to a lane could otherwise be taken to change
   a pointer or count in *s, reloaded on every bond. */
DEM_FN void dem__bond_gather(const dem_system *s, int k0, int nk, int ang, dem__bond_lanes *L) {
    const dem_real *x = s->p.x, *y = s->p.y, *th = s->p.theta, *rad = s->p.radius;
    const int *bi = s->b.i, *bj = s->b.j;
    const unsigned char *broken = s->b.broken;
    int l;
    unsigned n = (unsigned)s->p.n;
    double d2_even = 1;
    dem__bond_lanes_per_bond(&s->b, k0, nk, L);
    for (l = 0; l < DEM__BOND_BLOCK; ++l) {
        int k = k0 + l, a = 0, c = 0, what = l >= nk || broken[k] ? DEM__LANE_IDLE : DEM__LANE_BOND;
        double d2 = 1;
        if (what == DEM__LANE_BOND) {
            a = bi[k]; c = bj[k];
            if (((unsigned)a >= n) | ((unsigned)c >= n)) what = DEM__LANE_BAD;
        }
        if (what != DEM__LANE_BOND) {
            dem__bond_lane_idle(L, l, what);
        } else {
            double dx = (double)x[c] - (double)x[a], dy = (double)y[c] - (double)y[a];
            d2 = dx * dx + dy * dy;
            L->what[l] = DEM__LANE_BOND; L->a[l] = a; L->c[l] = c;
            L->dx[l] = dx; L->dy[l] = dy;
            L->ri[l] = (double)rad[a]; L->rj[l] = (double)rad[c];
            L->live[l] = 1;
            if (ang) {
                L->ti[l] = (double)th[a]; L->tj[l] = (double)th[c];
            } else {
                L->sh[l] = 0; L->bend[l] = 0;
            }
        }
        if (l % 2 == 0) d2_even = d2;
        else dem__sqrt2(d2_even, d2, L->d + l - 1);
    }
}

/* The three loops below have no branch and no call, so that they vectorise.
   The stretch, the reciprocals and the unit vector; slow where d is not positive (and in
   idle lanes, whose tracked state is then kept). */
DEM_FN void dem__bond_lanes_frame(const dem_params *q, dem__bond_lanes *DEM__RESTRICT L,
                                  const dem_real *DEM__RESTRICT rest) {
    const double lambda = q->bond_lambda;
    int l;
    for (l = 0; l < DEM__BOND_BLOCK; ++l) {
        double ri = L->ri[l], rj = L->rj[l], inv_d = 1 / L->d[l];
        L->stretch[l] = L->d[l] - (double)rest[l];
        L->inv_d[l] = inv_d;
        L->nx[l] = L->dx[l] * inv_d;
        L->ny[l] = L->dy[l] * inv_d;
        L->inv_rb[l] = 1 / (lambda * (ri < rj ? ri : rj));
        L->slow[l] = ((L->d[l] > 0) & (L->live[l] != 0)) ? 0.0 : 1.0;
    }
}

/* The tracked angle (dem__bond_angles_tracked without its branches), read
   from the work block's state at bond k0 (arrays padded to whole blocks):
   slow where the series does not apply or an angle would be wrapped. The
   state to write back goes to the lanes: advanced, or (slow and idle lanes)
   as it was, for the bond's own evaluation or for none. */
DEM_FN void dem__bond_lanes_angles(dem__bond_lanes *DEM__RESTRICT L, const dem_real *DEM__RESTRICT ai,
                                   const dem_real *DEM__RESTRICT aj, const dem_real *DEM__RESTRICT bphi,
                                   const dem_real *DEM__RESTRICT bux, const dem_real *DEM__RESTRICT buy) {
    const double pi = DEM__PI;
    int l;
    for (l = 0; l < DEM__BOND_BLOCK; ++l) {
        double ux = (double)bux[l], uy = (double)buy[l], nx = L->nx[l], ny = L->ny[l];
        double sn = ux * ny - uy * nx, cs = ux * nx + uy * ny, phi0 = (double)bphi[l], phi, al_i, al_j, bend;
        int series, take;
        phi = phi0 + dem__turn_series(sn, cs, &series);
        al_i = L->ti[l] - phi - (double)ai[l];
        al_j = L->tj[l] - phi - (double)aj[l];
        bend = al_j - al_i;
        L->sh[l] = L->ri[l] * al_i + L->rj[l] * al_j;
        L->bend[l] = bend;
        /* one condition for every select (a select on the result of another
           is threaded into branches, and the loop would not vectorise) */
        take = (L->slow[l] == 0) & series & (al_i <= pi) & (al_i >= -pi) & (al_j <= pi) & (al_j >= -pi) &
               (bend <= pi) & (bend >= -pi);
        L->slow[l] = take ? 0.0 : 1.0;
        L->phi[l] = take ? phi : phi0;
        L->ux[l] = take ? nx : ux;
        L->uy[l] = take ? ny : uy;
    }
}

/* The tracked state back to the work block (a loop of its own: a store of
   either the old or the new value in the loop above would be compiled as a
   conditional store, which does not vectorise). */
DEM_FN void dem__bond_lanes_commit(const dem__bond_lanes *DEM__RESTRICT L, dem_real *DEM__RESTRICT bphi,
                                   dem_real *DEM__RESTRICT bux, dem_real *DEM__RESTRICT buy) {
    int l;
    for (l = 0; l < DEM__BOND_BLOCK; ++l) {
        bphi[l] = (dem_real)L->phi[l];
        bux[l] = (dem_real)L->ux[l];
        buy[l] = (dem_real)L->uy[l];
    }
}

/* The bond law on every lane, and the breaking test's comparisons (which
   count only where the strengths are finite). */
DEM_FN void dem__bond_lanes_law(const dem_params *q, dem__bond_lanes *DEM__RESTRICT L,
                                const dem_real *DEM__RESTRICT factor) {
    const double ts = q->bond_tensile_strength, ss = q->bond_shear_strength;
    int l;
    for (l = 0; l < DEM__BOND_BLOCK; ++l) {
        dem__bond_force f;
        dem__bond_law(q, L->ri[l], L->rj[l], L->stretch[l], L->sh[l], L->bend[l], L->nx[l], L->ny[l], L->inv_d[l],
                      L->inv_rb[l], &f);
        L->fjx[l] = f.fjx; L->fjy[l] = f.fjy; L->tqi[l] = f.tqi; L->tqj[l] = f.tqj;
        L->special[l] = ((L->slow[l] != 0) | (f.sigma >= (double)factor[l] * ts) | (f.tau >= (double)factor[l] * ss)) ? 1.0 : 0.0;
    }
}

/* Whether bond k breaks under f (strengths scaled by its factor). */
DEM_FN int dem__bond_breaks(const dem_system *s, int k, const dem__bond_force *f) {
    double factor = s->b.strength ? (double)s->b.strength[k] : 1.0;
    return f->sigma >= factor * s->prm.bond_tensile_strength || f->tau >= factor * s->prm.bond_shear_strength;
}

/* Bond k breaks: marked, counted and listed (it does nothing more). */
DEM_FN void dem__bond_break(dem_system *s, int k, dem__bond_tally *t) {
    s->b.broken[k] = 1;
    s->n_broken++;
    if (t->listed < s->broken_cap) s->broken_list[t->listed++] = k;
    else if (s->broken_list || s->broken_cap) t->st = DEM_ERR_CAPACITY;
}

/* Holds disk a (writing back the one held before; -1: none). */
DEM_FN void dem__bond_hold(dem_system *s, int a, dem__bond_tally *t) {
    dem_particles *p = &s->p;
    if (t->held == a) return;
    if (t->held >= 0) { p->fx[t->held] = t->hx; p->fy[t->held] = t->hy; p->torque[t->held] = t->ht; }
    t->held = a;
    if (a >= 0) { t->hx = p->fx[a]; t->hy = p->fy[a]; t->ht = p->torque[a]; }
}

/* Bond k between a and c, one at a time (float builds' angular bonds): its
   break, or its force and torques summed into the disks. */
DEM_FN void dem__bond_apply(dem_system *s, int k, int a, int c, const dem__bond_force *f, dem__bond_tally *t) {
    dem_particles *p = &s->p;
    if (t->breaks && dem__bond_breaks(s, k, f)) { dem__bond_break(s, k, t); return; }
    dem__bond_hold(s, a, t);
    p->fx[c] += (dem_real)f->fjx; p->fy[c] += (dem_real)f->fjy;
    t->hx -= (dem_real)f->fjx; t->hy -= (dem_real)f->fjy;
    if (s->prm.rotation) {
        t->ht += (dem_real)f->tqi;
        p->torque[c] += (dem_real)f->tqj;
    }
}

/* The block's bonds in their order, as dem__bond_apply would apply them, a
   slow lane evaluated on its own; the held disk in locals (a store to the
   disks' arrays could otherwise be taken to change it). */
DEM_FN void dem__bond_block_apply(dem_system *s, const dem__work *wk, int k0, int nk, const dem__bond_lanes *L,
                                  dem__bond_tally *t) {
    dem_real *fx = s->p.fx, *fy = s->p.fy, *tq = s->p.torque, hx = t->hx, hy = t->hy, ht = t->ht;
    int rot = s->prm.rotation, breaks = t->breaks, held = t->held, l;
    for (l = 0; l < nk; ++l) {
        int k = k0 + l, a = L->a[l], c = L->c[l];
        double fjx = L->fjx[l], fjy = L->fjy[l], tqi = L->tqi[l], tqj = L->tqj[l];
        if (L->special[l] != 0) { /* idle, bad, evaluated on its own, or breaking */
            dem__bond_force f;
            int brk = breaks;
            if (L->what[l] != DEM__LANE_BOND) {
                if (L->what[l] == DEM__LANE_BAD) t->st = DEM_ERR_BAD_BOND;
                continue;
            }
            if (L->slow[l] != 0) {
                dem__bond_eval(s, wk, k, a, c, &f, NULL);
                fjx = f.fjx; fjy = f.fjy; tqi = f.tqi; tqj = f.tqj;
                brk = breaks && dem__bond_breaks(s, k, &f);
            }
            if (brk) { dem__bond_break(s, k, t); continue; }
        }
        if (a != held) {
            if (held >= 0) { fx[held] = hx; fy[held] = hy; tq[held] = ht; }
            held = a; hx = fx[a]; hy = fy[a]; ht = tq[a];
        }
        fx[c] += (dem_real)fjx; fy[c] += (dem_real)fjy;
        hx -= (dem_real)fjx; hy -= (dem_real)fjy;
        if (rot) { ht += (dem_real)tqi; tq[c] += (dem_real)tqj; }
    }
    t->held = held; t->hx = hx; t->hy = hy; t->ht = ht;
}

/* The gathered lanes' frames, tracked angles (angular bonds) and law. */
DEM_FN void dem__bond_lanes_eval(const dem_params *q, const dem__work *wk, int k0, int ang, dem__bond_lanes *L) {
    dem__bond_lanes_frame(q, L, L->rest);
    if (ang) {
        dem__bond_lanes_angles(L, L->ai, L->aj, wk->bphi + k0, wk->bux + k0, wk->buy + k0);
        dem__bond_lanes_commit(L, wk->bphi + k0, wk->bux + k0, wk->buy + k0);
    }
    dem__bond_lanes_law(q, L, L->factor);
}

#if DEM__AVX2
/* The same loops for AVX2, four lanes an instruction (flatten: the loops are
   compiled inside it, for its target) */
__attribute__((target("avx2"), flatten)) static inline void dem__bond_lanes_eval_avx2(const dem_params *q,
    const dem__work *wk, int k0, int ang, dem__bond_lanes *L) {
    dem__bond_lanes_eval(q, wk, k0, ang, L);
}
#endif

/* Bonds k0 .. k0 + nk - 1 through the lanes: gathered, their frames, their
   tracked angles (angular bonds), the law. */
DEM_FN void dem__bond_block_eval(const dem_system *s, const dem__work *wk, int k0, int nk, int ang,
                                 dem__bond_lanes *L) {
    dem__bond_gather(s, k0, nk, ang, L);
#if DEM__AVX2
    if (__builtin_cpu_supports("avx2")) { dem__bond_lanes_eval_avx2(&s->prm, wk, k0, ang, L); return; }
#endif
    dem__bond_lanes_eval(&s->prm, wk, k0, ang, L);
}

/* The tally of a bond pass: nothing listed, nothing held. */
DEM_FN dem__bond_tally dem__bond_tally_start(const dem_params *q) {
    dem__bond_tally t;
    t.listed = 0; t.st = DEM_OK; t.held = -1; t.hx = t.hy = t.ht = 0;
    t.breaks = q->bond_tensile_strength < HUGE_VAL || q->bond_shear_strength < HUGE_VAL;
    return t;
}

/* Whether the bond pass takes the bonds one by one: float builds' angular
   bonds, whose angles come from atan2. */
DEM_FN int dem__bonds_one_by_one(const dem_params *q) { return dem__bonds_angular(q) && !DEM__TRACK_ANGLES; }

#if !DEM__THREADS
/* The intact bonds: each bond's force and torques, or its break.
   DEM_ERR_CAPACITY when more bonds broke than broken_list holds (all are
   marked broken either way), DEM_ERR_BAD_BOND for an index that is not a
   disk's (that bond is skipped). */
DEM_FN int dem__bond_forces(dem_system *s, const dem__work *wk) {
    dem__bond_tally t = dem__bond_tally_start(&s->prm);
    int ang = dem__bonds_angular(&s->prm), k;
    if (dem__bonds_one_by_one(&s->prm)) {
        for (k = 0; k < s->b.n; ++k) {
            int what = dem__bond_what(s, k), a = s->b.i[k], c = s->b.j[k];
            dem__bond_force f;
            if (what != DEM__LANE_BOND) { if (what == DEM__LANE_BAD) t.st = DEM_ERR_BAD_BOND; continue; }
            dem__bond_eval(s, NULL, k, a, c, &f, NULL);
            dem__bond_apply(s, k, a, c, &f, &t);
        }
    } else {
        dem__bond_lanes L;
        dem__bond_lanes_init(&L);
        for (k = 0; k < s->b.n; k += DEM__BOND_BLOCK) {
            int nk = s->b.n - k < DEM__BOND_BLOCK ? s->b.n - k : DEM__BOND_BLOCK;
            dem__bond_block_eval(s, wk, k, nk, ang, &L);
            dem__bond_block_apply(s, wk, k, nk, &L, &t);
        }
    }
    dem__bond_hold(s, -1, &t);
    s->n_broken_total += s->n_broken;
    return t.st;
}
#endif

/* What a contact does: the force on its second body (on the first the
   opposite) and the torques r_i f_t, r_j f_t it takes from its disks. */
typedef struct dem__contact_push {
    double fcx, fcy, tqi, tqj;
} dem__contact_push;

/* Contact entry k between disk a and disk c (or wall -1 - c), through the
   one contact law: its spring advanced (cleared when apart). Returns 1 when
   the two touch (then *o is what the contact does); *st = DEM_ERR_BLOW_UP
   for an overlap beyond the smaller radius. */
DEM_FN int dem__contact_eval(dem_system *s, int k, int a, int c, double zeta, double dt, int *st,
                             dem__contact_push *o) {
    const dem_params *q = &s->prm;
    dem__touch t;
    double fn, ft, ut;
    if (!(c < 0 ? dem__wall_touch(s, a, -1 - c, q->rotation, &t) : dem__pair_touch(s, a, c, q->rotation, &t))) {
        s->c.ut[k] = 0;
        return 0;
    }
    if (t.ov > t.rmin) *st = DEM_ERR_BLOW_UP;
    ut = (double)s->c.ut[k];
    fn = dem__contact_law(t.ov, t.vn, t.vt, t.meff, t.mu, q->contact_kn, q->contact_kt, zeta, dt, &ut, &ft);
    s->c.ut[k] = (dem_real)ut;
    /* force on the second body: fn n + ft t; torques -r ft on both */
    o->fcx = fn * t.nx + ft * t.tx;
    o->fcy = fn * t.ny + ft * t.ty;
    o->tqi = t.ri * ft;
    o->tqj = t.rj * ft;
    return 1;
}

/* Whether contact entry k is skipped: a pair joined by an intact bond.
   *bad = 1 for an entry that is not dem.h's (skipped too). */
DEM_FN int dem__contact_skipped(const dem_system *s, int a, int c, int bond, int *bad) {
    unsigned n = (unsigned)s->p.n;
    /* almost every entry is a pair of disks joined by an intact bond: that case first */
    if ((((unsigned)a < n) & ((unsigned)c < n) & ((unsigned)bond < (unsigned)s->b.n)) && !s->b.broken[bond]) {
        *bad = 0;
        return 1;
    }
    *bad = ((unsigned)a >= n) | (c >= s->p.n) | (c < -s->w.n) | (bond >= s->b.n);
    return *bad || (c >= 0 && bond >= 0 && !s->b.broken[bond]);
}

#if !DEM__THREADS
/* What contact o does, summed into its disks (or disk and wall). */
DEM_FN void dem__contact_apply(dem_system *s, int a, int c, const dem__contact_push *o) {
    dem_particles *p = &s->p;
    int rot = s->prm.rotation;
    p->fx[a] -= (dem_real)o->fcx;
    p->fy[a] -= (dem_real)o->fcy;
    if (rot) p->torque[a] -= (dem_real)o->tqi;
    if (c < 0) {
        if (dem__flag(p, a) == DEM_GHOST) return; /* its owner books the wall's force */
        s->w.fx[-1 - c] += (dem_real)o->fcx;
        s->w.fy[-1 - c] += (dem_real)o->fcy;
    } else {
        p->fx[c] += (dem_real)o->fcx;
        p->fy[c] += (dem_real)o->fcy;
        if (rot) p->torque[c] -= (dem_real)o->tqj;
    }
}

/* The listed contacts (disk-disk and disk-wall), a pair joined by an intact
   bond skipped. DEM_ERR_BLOW_UP for an overlap beyond the smaller radius;
   DEM_ERR_NOT_PREPARED for an entry that is not dem.h's (skipped). The list
   is read through locals (a store in the loop could otherwise be taken to
   change them). */
DEM_FN int dem__contact_forces(dem_system *s, double dt) {
    const int *ci = s->c.i, *cj = s->c.j, *cb = s->c.bond;
    int nc = s->c.n, k, st = DEM_OK, touching = 0, bad;
    double zeta = dem__zeta(s->prm.restitution);
    for (k = 0; k < nc; ++k) {
        int a = ci[k], c = cj[k];
        dem__contact_push o;
        if (dem__contact_skipped(s, a, c, cb[k], &bad)) { if (bad) st = DEM_ERR_NOT_PREPARED; continue; }
        if (!dem__contact_eval(s, k, a, c, zeta, dt, &st, &o)) continue;
        ++touching;
        dem__contact_apply(s, a, c, &o);
    }
    s->n_touching += touching;
    return st;
}
#endif

#if DEM__THREADS
/* ---- the bonds and contacts on threads ------------------------------------

   Owner computes: each bond and each contact entry is evaluated on some
   thread into its own outcome in the work block; the breaks are then taken
   in bond order, on one thread; and each disk (each wall) sums the outcomes
   of its bonds and then of its entries in the order of the one-thread passes
   (see dem__own_sum), so the sums are theirs to the bit whatever the number
   of threads. */

/* a bond's or an entry's outcome */
enum { DEM__OUT_APPLY = 0, DEM__OUT_NONE = 1, DEM__OUT_BREAK = 2, DEM__OUT_BAD = 3 };

/* Bond k's outcome: DEM__OUT_APPLY with the force and torques f, or another
   outcome (f not read). Returns 1 for a break or a bad bond, which the
   one-thread settling looks at. */
DEM_FN int dem__bond_store(const dem__work *wk, int k, int out, const dem__bond_force *f) {
    wk->bstat[k] = (unsigned char)out;
    if (out == DEM__OUT_APPLY) {
        wk->bfx[k] = (dem_real)f->fjx; wk->bfy[k] = (dem_real)f->fjy;
        wk->btqi[k] = (dem_real)f->tqi; wk->btqj[k] = (dem_real)f->tqj;
    }
    return out >= DEM__OUT_BREAK;
}

/* The outcomes of a block's bonds, decided as dem__bond_block_apply decides
   them; returns how many broke or were bad. */
DEM_FN int dem__bond_block_store(const dem_system *s, const dem__work *wk, int k0, int nk, const dem__bond_lanes *L,
                                 int breaks) {
    int l, special = 0;
    for (l = 0; l < nk; ++l) {
        int k = k0 + l, out = DEM__OUT_APPLY;
        dem__bond_force f;
        f.fjx = L->fjx[l]; f.fjy = L->fjy[l]; f.tqi = L->tqi[l]; f.tqj = L->tqj[l];
        if (L->special[l] != 0) {
            int brk = breaks;
            if (L->what[l] != DEM__LANE_BOND) {
                out = L->what[l] == DEM__LANE_BAD ? DEM__OUT_BAD : DEM__OUT_NONE;
            } else {
                if (L->slow[l] != 0) {
                    dem__bond_eval(s, wk, k, L->a[l], L->c[l], &f, NULL);
                    brk = breaks && dem__bond_breaks(s, k, &f);
                }
                if (brk) out = DEM__OUT_BREAK;
            }
        }
        special += dem__bond_store(wk, k, out, &f);
    }
    return special;
}

/* The same, one bond at a time (float builds' angular bonds). */
DEM_FN int dem__bond_block_store_one_by_one(const dem_system *s, int k0, int nk, int breaks, const dem__work *wk) {
    int l, special = 0;
    for (l = 0; l < nk; ++l) {
        int k = k0 + l, what = dem__bond_what(s, k), out = DEM__OUT_APPLY;
        dem__bond_force f;
        memset(&f, 0, sizeof f);
        if (what != DEM__LANE_BOND) {
            out = what == DEM__LANE_BAD ? DEM__OUT_BAD : DEM__OUT_NONE;
        } else {
            dem__bond_eval(s, NULL, k, s->b.i[k], s->b.j[k], &f, NULL);
            if (breaks && dem__bond_breaks(s, k, &f)) out = DEM__OUT_BREAK;
        }
        special += dem__bond_store(wk, k, out, &f);
    }
    return special;
}

/* Every bond's outcome, a block of bonds per task. */
DEM_FN void dem__bond_outcomes(const dem_system *s, const dem__work *wk, int breaks) {
    int nb = s->b.n, nblk = (nb + DEM__BOND_BLOCK - 1) / DEM__BOND_BLOCK, blk;
    int ang = dem__bonds_angular(&s->prm), one = dem__bonds_one_by_one(&s->prm);
    DEM__OMP(omp parallel for schedule(static) if (nb >= DEM__OMP_MIN))
    for (blk = 0; blk < nblk; ++blk) {
        int k0 = blk * DEM__BOND_BLOCK, nk = nb - k0 < DEM__BOND_BLOCK ? nb - k0 : DEM__BOND_BLOCK;
        if (one) {
            wk->bspecial[blk] = dem__bond_block_store_one_by_one(s, k0, nk, breaks, wk);
        } else {
            dem__bond_lanes L;
            dem__bond_lanes_init(&L);
            dem__bond_block_eval(s, wk, k0, nk, ang, &L);
            wk->bspecial[blk] = dem__bond_block_store(s, wk, k0, nk, &L, breaks);
        }
    }
}

/* The breaks and the bad bonds, in bond order (as the one-thread pass meets them). */
DEM_FN void dem__bond_settle(dem_system *s, const dem__work *wk, dem__bond_tally *t) {
    int nb = s->b.n, blk, k;
    for (blk = 0; blk * DEM__BOND_BLOCK < nb; ++blk) {
        if (!wk->bspecial[blk]) continue;
        for (k = blk * DEM__BOND_BLOCK; k < nb && k < (blk + 1) * DEM__BOND_BLOCK; ++k) {
            if (wk->bstat[k] == DEM__OUT_BAD) t->st = DEM_ERR_BAD_BOND;
            else if (wk->bstat[k] == DEM__OUT_BREAK) dem__bond_break(s, k, t);
        }
    }
}

/* Every contact entry's outcome; *touching how many touch; the status of
   the one-thread pass (the last entry's in list order that had one). */
DEM_FN int dem__contact_outcomes(dem_system *s, const dem__work *wk, double dt, int *touching) {
    int nc = s->c.n, k, count = 0, last_bad = -1, last_blow = -1;
    double zeta = dem__zeta(s->prm.restitution);
    DEM__OMP(omp parallel for schedule(static) reduction(+: count) reduction(max: last_bad, last_blow) if (nc >= DEM__OMP_MIN))
    for (k = 0; k < nc; ++k) {
        int a = s->c.i[k], c = s->c.j[k], bad, est = DEM_OK, out = DEM__OUT_NONE;
        dem__contact_push o;
        if (dem__contact_skipped(s, a, c, s->c.bond[k], &bad)) {
            if (bad && k > last_bad) last_bad = k;
        } else if (dem__contact_eval(s, k, a, c, zeta, dt, &est, &o)) {
            out = DEM__OUT_APPLY;
            ++count;
            if (est != DEM_OK && k > last_blow) last_blow = k;
            wk->cfx[k] = (dem_real)o.fcx; wk->cfy[k] = (dem_real)o.fcy;
            wk->cti[k] = (dem_real)o.tqi; wk->ctj[k] = (dem_real)o.tqj;
        }
        wk->cstat[k] = (unsigned char)out;
    }
    *touching = count;
    if (last_bad < 0 && last_blow < 0) return DEM_OK;
    return last_bad > last_blow ? DEM_ERR_NOT_PREPARED : DEM_ERR_BLOW_UP;
}

/* Disk i's bonds, then its entries, onto its body force, in the order in
   which the one-thread passes sum them: bonds in bond order; then the
   entries in list order, which is first those where i is the second disk
   (they belong to lower disks, listed earlier) and then its own run.
   Returns 1 when an owner record no longer names disk i (a bond or the list
   changed by hand since the last rebuild: skipped). */
DEM_FN int dem__own_sum(dem_system *s, const dem__work *wk, int i) {
    dem_particles *p = &s->p;
    int rot = s->prm.rotation, nc = s->c.n, o, k, stale = 0;
    dem_real fx = p->fx[i], fy = p->fy[i], tq = p->torque[i];
    for (o = wk->own_start[i]; o < wk->own_start[i + 1]; ++o) {
        int second = wk->own_bond[o] & 1;
        k = wk->own_bond[o] >> 1;
        if (wk->bstat[k] != DEM__OUT_APPLY) continue;
        if ((second ? s->b.j[k] : s->b.i[k]) != i) { stale = 1; continue; }
        if (second) { fx += wk->bfx[k]; fy += wk->bfy[k]; if (rot) tq += wk->btqj[k]; }
        else { fx -= wk->bfx[k]; fy -= wk->bfy[k]; if (rot) tq += wk->btqi[k]; }
    }
    for (o = wk->own_second[i]; o < wk->own_second[i + 1]; ++o) {
        k = wk->own_entry[o];
        if (k >= nc || wk->cstat[k] != DEM__OUT_APPLY) continue;
        if (s->c.j[k] != i) { stale = 1; continue; }
        fx += wk->cfx[k]; fy += wk->cfy[k];
        if (rot) tq -= wk->ctj[k];
    }
    for (k = wk->own_first[i]; k < wk->own_first[i + 1] && k < nc; ++k) {
        if (wk->cstat[k] != DEM__OUT_APPLY) continue;
        if (s->c.i[k] != i) { stale = 1; continue; }
        fx -= wk->cfx[k]; fy -= wk->cfy[k];
        if (rot) tq -= wk->cti[k];
    }
    p->fx[i] = fx; p->fy[i] = fy;
    if (rot) p->torque[i] = tq;
    return stale;
}

/* Each wall's entries, in list order. */
DEM_FN void dem__own_wall_sums(dem_system *s, const dem__work *wk) {
    int w, o, nc = s->c.n;
    for (w = 0; w < s->w.n; ++w)
        for (o = wk->wall_start[w]; o < wk->wall_start[w + 1]; ++o) {
            int k = wk->wall_entry[o];
            if (k >= nc || wk->cstat[k] != DEM__OUT_APPLY || s->c.j[k] != -1 - w) continue;
            if (s->c.i[k] >= 0 && s->c.i[k] < s->p.n && dem__flag(&s->p, s->c.i[k]) == DEM_GHOST) continue;
            s->w.fx[w] += wk->cfx[k];
            s->w.fy[w] += wk->cfy[k];
        }
}

/* The bonds and the contacts, owner computes. Statuses as dem__pair_forces;
   DEM_ERR_NOT_PREPARED also for a bond or entry changed by hand since the
   last rebuild (skipped: call dem_prepare). */
DEM_FN int dem__pair_forces_owned(dem_system *s, const dem__work *wk, double dt) {
    dem__bond_tally t = dem__bond_tally_start(&s->prm);
    int n = s->p.n, i, touching = 0, stale = 0, st;
    dem__bond_outcomes(s, wk, t.breaks);
    dem__bond_settle(s, wk, &t);
    s->n_broken_total += s->n_broken;
    st = dem__contact_outcomes(s, wk, dt, &touching);
    s->n_touching += touching;
    DEM__OMP(omp parallel for schedule(static) reduction(|: stale) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) stale |= dem__own_sum(s, wk, i);
    dem__own_wall_sums(s, wk);
    if (stale && st == DEM_OK) st = DEM_ERR_NOT_PREPARED;
    return st ? st : t.st;
}
#endif

/* One component damped: f - alpha |f| sign(v) - gamma m v (the sign from
   two comparisons, not branches: v's sign is unpredictable). */
DEM_FN double dem__damped(double f0, double v, double al, double ga, double m) {
    return f0 - al * fabs(f0) * (double)((v > 0) - (v < 0)) - ga * m * v;
}

/* Local and viscous damping of free disk i. */
DEM_FN void dem__damp_one(dem_particles *p, int i, double al, double ga, int rot) {
    p->fx[i] = (dem_real)dem__damped((double)p->fx[i], (double)p->vx[i], al, ga, (double)p->mass[i]);
    p->fy[i] = (dem_real)dem__damped((double)p->fy[i], (double)p->vy[i], al, ga, (double)p->mass[i]);
    if (rot) p->torque[i] = (dem_real)dem__damped((double)p->torque[i], (double)p->omega[i], al, ga, (double)p->inertia[i]);
}

/* Whether damping is on. */
DEM_FN int dem__damping(const dem_params *q) { return q->local_damping > 0 || q->viscous_damping > 0; }

/* The damping of the free disks. */
DEM_FN void dem__damp(dem_system *s) {
    int i, n = s->p.n;
    DEM__OMP(omp parallel for schedule(static) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i)
        if (dem__flag(&s->p, i) == DEM_FREE)
            dem__damp_one(&s->p, i, s->prm.local_damping, s->prm.viscous_damping, s->prm.rotation);
}

/* The bonds and the contacts, summed onto the body forces. Returns the
   contacts' status if any (DEM_ERR_BLOW_UP, DEM_ERR_NOT_PREPARED), else the
   bonds' (DEM_ERR_CAPACITY, DEM_ERR_BAD_BOND). */
DEM_FN int dem__pair_forces(dem_system *s, const dem__work *wk, double dt) {
    s->n_broken = 0;
    s->n_touching = 0;
#if DEM__THREADS
    return dem__pair_forces_owned(s, wk, dt);
#else
    {
        int st_bonds = dem__bond_forces(s, wk), st_contacts = dem__contact_forces(s, dt);
        return st_contacts ? st_contacts : st_bonds;
    }
#endif
}

/* Evaluates every force and torque at the present positions, with the
   velocities as they are (the half-step velocities inside dem_step);
   tangential springs advance by v_t dt. Statuses as dem__pair_forces. (A
   step sets the body forces in its drift instead.) */
DEM_FN int dem__forces(dem_system *s, double dt) {
    dem__work wk;
    int st;
    if (dem__work_of(s, &wk) != DEM_OK) return DEM_ERR_WORK_SIZE;
    dem__body_forces(s);
    st = dem__pair_forces(s, &wk, dt);
    if (dem__damping(&s->prm)) dem__damp(s);
    return st;
}

/* v - v: 0 for a finite v, NaN otherwise (a sum of them is 0 iff all are
   finite; in dem_real, so that float builds convert nothing). */
DEM_FN dem_real dem__nan_unless_finite(dem_real v) { return v - v; }

/* Whether every force, torque and wall force is finite. */
DEM_FN int dem__forces_finite(const dem_system *s) {
    const dem_particles *p = &s->p;
    dem_real z = 0;
    int i, k, n = p->n;
    /* the sum is 0 or NaN whatever its order: threads may split it */
    DEM__OMP(omp parallel for schedule(static) reduction(+: z) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i)
        z += dem__nan_unless_finite(p->fx[i]) + dem__nan_unless_finite(p->fy[i]) + dem__nan_unless_finite(p->torque[i]);
    for (k = 0; k < s->w.n; ++k) z += dem__nan_unless_finite(s->w.fx[k]) + dem__nan_unless_finite(s->w.fy[k]);
    return z == 0;
}

/* ==== set-up and step ======================================================================= */

/* Validates (as dem_check), builds the Verlet list at the present positions
   and evaluates the forces (tangential springs as they are). Call once
   before dem_step, and again after changing a count, a position by hand, a
   radius, mass or inertia, a bond or a wall. On any failure the system is
   not prepared (but for DEM_ERR_BLOW_UP, an overlap beyond a radius: the
   steps may push it apart); on one of dem_check's statuses nothing was
   written; DEM_ERR_NON_FINITE when a first force is not finite. */
DEM_FN int dem_prepare(dem_system *s) {
    dem__work wk;
    long rebuilds, broken_total;
    int st, k, prev = 0, old_n;
    if (s) s->prep.done = s->prep.moved = s->prep.must_rebuild = 0;
    if ((st = dem__check_all(s, 1, NULL)) != DEM_OK) return st;
    dem__work_of(s, &wk);
    /* keep the contact history only if the old list is one dem.h could have written */
    old_n = s->c.n;
    if (s->c.n < 0 || s->c.n > s->c.cap) s->c.n = 0;
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k];
        if (a < prev || a >= s->p.n || c >= s->p.n || (c >= 0 && c <= a) || c < -s->w.n) break;
        prev = a;
    }
    if (k < s->c.n) s->c.n = 0;
    rebuilds = s->rebuilds; broken_total = s->n_broken_total;
    s->rebuilds = 0;
    s->n_broken_total = 0;
    if ((st = dem__rebuild(s, &wk)) != DEM_OK) { /* as it was */
        s->c.n = old_n; s->rebuilds = rebuilds; s->n_broken_total = broken_total;
        return st;
    }
    dem__bond_track_init(s, &wk);
    s->prep.n = s->p.n; s->prep.nb = s->b.n; s->prep.nw = s->w.n; s->prep.cap = s->c.cap;
    s->prep.k = dem__stiffest(&s->prm); s->prep.kb = s->prm.bond_kb;
    /* a limit that underflows is 0 here: dem_step then says so */
    if (dem__critical_dt(s, s->prep.k, s->prep.kb, &s->prep.dt_crit) != DEM_OK) s->prep.dt_crit = 0;
    s->prep.done = 1;
    st = dem__forces(s, 0);
    if (!dem__forces_finite(s)) { s->prep.done = 0; return DEM_ERR_NON_FINITE; }
    return st == DEM_ERR_CAPACITY ? DEM_OK : st;
}

/* dt against dem_critical_dt, recomputed (one pass) only when the
   stiffnesses changed since it was last computed. */
DEM_FN int dem__dt_allowed(dem_system *s, double dt) {
    double k = dem__stiffest(&s->prm), kb = s->prm.bond_kb;
    int st;
    if (s->prm.allow_large_dt) return DEM_OK;
    if (k != s->prep.k || kb != s->prep.kb) {
        if ((st = dem__critical_dt(s, k, kb, &s->prep.dt_crit)) != DEM_OK) return st;
        s->prep.k = k; s->prep.kb = kb;
    }
    if (!(s->prep.dt_crit > 0)) return DEM_ERR_NO_STABLE_STEP;
    return dt > s->prep.dt_crit ? DEM_ERR_UNSTABLE : DEM_OK;
}

/* What dem_step checks before anything moves: O(1) but for a changed
   stiffness (one pass, see dem__dt_allowed). */
DEM_FN int dem__step_ready(dem_system *s, double dt, dem__work *wk) {
    int st;
    if ((st = dem__check_views(s)) != DEM_OK) return st;
    /* parameters may change between steps: O(1) to check, and a bad one must not run */
    if ((st = dem__check_params(&s->prm)) != DEM_OK) return st;
    if (!(dt > 0) || !dem__finite(dt)) return DEM_ERR_BAD_STEP;
    if ((st = dem__work_of(s, wk)) != DEM_OK) return st;
    if (!s->prep.done || s->prep.n != s->p.n || s->prep.nb != s->b.n || s->prep.nw != s->w.n ||
        s->prep.cap != s->c.cap || s->c.n < 0 || s->c.n > s->c.cap)
        return DEM_ERR_NOT_PREPARED;
    return dem__dt_allowed(s, dt);
}

/* A force-driven wall's velocity change over h: 0 for a velocity-driven wall. */
DEM_FN int dem__wall_dv(const dem_walls *w, int k, double h, double *dvx, double *dvy) {
    if (dem__wmode(w, k) != DEM_WALL_FORCE) return 0;
    *dvx = h * (double)(w->fext_x[k] + w->fx[k]) / (double)w->mass[k];
    *dvy = h * (double)(w->fext_y[k] + w->fy[k]) / (double)w->mass[k];
    return 1;
}

/* Disk i over the coming step (kicked: its first half kick included): the
   square of its move and of its distance, at the step's end, from its place
   at the last rebuild. */
DEM_FN void dem__disk_moves(const dem_particles *p, const dem__work *wk, int i, double h, double dt, int kicked,
                            double *step2, double *dist2) {
    double vx = (double)p->vx[i], vy = (double)p->vy[i], ex, ey;
    if (kicked) {
        vx += h * (double)p->fx[i] / (double)p->mass[i];
        vy += h * (double)p->fy[i] / (double)p->mass[i];
    }
    *step2 = dt * dt * (vx * vx + vy * vy);
    ex = (double)p->x[i] + dt * vx - (double)wk->xref[i];
    ey = (double)p->y[i] + dt * vy - (double)wk->yref[i];
    *dist2 = ex * ex + ey * ey;
}

/* Where the step would take every disk (but the ghosts) and wall, without
   writing anything: v[0] the largest squared distance from its place at the
   last rebuild at the step's end, v[1] the largest squared move, v[2] 1 when
   one of them is not a number (else 0); for a sub-domain v[3..7] the
   bounding box of its disks (dem__box), the next rebuild's frame. Maxima,
   so that a sub-domain's values reduce over the ranks to the whole sample's. */
DEM_FN void dem__step_maxima(const dem_system *s, const dem__work *wk, double dt, double *v) {
    const dem_particles *p = &s->p;
    double h = 0.5 * dt, maxd = 0, maxstep = 0, a, b;
    const unsigned char *fl = p->flag;
    int i, k, bad = 0, n = p->n;
    /* maxima are exact in any order: threads may split them; without flags, no test per disk */
    if (!fl) {
        DEM__OMP(omp parallel for schedule(static) private(a, b) reduction(max: maxd, maxstep) reduction(|: bad) if (n >= DEM__OMP_MIN))
        for (i = 0; i < n; ++i) {
            dem__disk_moves(p, wk, i, h, dt, 1, &a, &b);
            if (a > maxstep) maxstep = a;
            if (b > maxd) maxd = b;
            bad |= (a != a) | (b != b);
        }
    } else {
        DEM__OMP(omp parallel for schedule(static) private(a, b) reduction(max: maxd, maxstep) reduction(|: bad) if (n >= DEM__OMP_MIN))
        for (i = 0; i < n; ++i) {
            if (fl[i] == DEM_GHOST) continue;
            dem__disk_moves(p, wk, i, h, dt, fl[i] == DEM_FREE, &a, &b);
            if (a > maxstep) maxstep = a;
            if (b > maxd) maxd = b;
            bad |= (a != a) | (b != b);
        }
    }
    for (k = 0; k < s->w.n; ++k) {
        double vx = (double)s->w.vx[k], vy = (double)s->w.vy[k], dvx, dvy, ex, ey, d2;
        if (dem__wall_dv(&s->w, k, h, &dvx, &dvy)) { vx += dvx; vy += dvy; }
        d2 = dt * dt * (vx * vx + vy * vy);
        if (d2 > maxstep) maxstep = d2;
        bad |= d2 != d2;
        ex = (double)s->w.px[k] + dt * vx - (double)wk->wref[2 * k];
        ey = (double)s->w.py[k] + dt * vy - (double)wk->wref[2 * k + 1];
        d2 = ex * ex + ey * ey;
        if (d2 > maxd) maxd = d2;
        bad |= d2 != d2;
    }
    v[0] = maxd; v[1] = maxstep; v[2] = bad ? 1 : 0;
    v[3] = v[4] = v[5] = v[6] = v[7] = 0;
    if (s->dom.n_total > 0 && dem__box(s, v + 3) != DEM_OK) v[2] = 1;
}

/* What the maxima v (dem__step_maxima's, over every rank for a sub-domain)
   mean, before anything moves: DEM_ERR_NON_FINITE, DEM_ERR_BLOW_UP (a move
   beyond skin / 2), or a rebuild of the list when something would end more
   than skin / 2 from its place at the last rebuild (that rebuild's status;
   a sub-domain's grid in the frame v[3..7]). */
DEM_FN int dem__step_decide(dem_system *s, const dem__work *wk, const double *v) {
    double half = 0.5 * s->prm.skin;
    int k;
    if (v[2] != 0 || v[0] != v[0] || v[1] != v[1]) return DEM_ERR_NON_FINITE;
    if (v[1] > half * half) return DEM_ERR_BLOW_UP;
    int st;
    if (!(v[0] > half * half) && !s->prep.must_rebuild) return DEM_OK;
    if (s->dom.n_total > 0) {
        double old[5];
        for (k = 0; k < 5; ++k) { old[k] = s->dom.box[k]; s->dom.box[k] = v[3 + k]; }
        if ((st = dem__rebuild(s, wk)) != DEM_OK)
            for (k = 0; k < 5; ++k) s->dom.box[k] = old[k];
    } else {
        st = dem__rebuild(s, wk);
    }
    if (st == DEM_OK) s->prep.must_rebuild = 0;
    return st;
}

/* Half a kick of disk i: v += h F / m (omega += h torque / I when rotating). */
DEM_FN void dem__kick(dem_particles *p, int i, double h, int rot) {
    p->vx[i] += (dem_real)(h * (double)p->fx[i] / (double)p->mass[i]);
    p->vy[i] += (dem_real)(h * (double)p->fy[i] / (double)p->mass[i]);
    if (rot) p->omega[i] += (dem_real)(h * (double)p->torque[i] / (double)p->inertia[i]);
}

/* Half a kick of wall k (force-driven walls only). */
DEM_FN void dem__wall_kick(dem_walls *w, int k, double h) {
    double dvx, dvy;
    if (!dem__wall_dv(w, k, h, &dvx, &dvy)) return;
    w->vx[k] += (dem_real)dvx;
    w->vy[k] += (dem_real)dvy;
}

/* The first half kick and the drift; then each disk's body force, the
   start of the force evaluation at the new positions (its old force is no
   longer needed). 1 when a disk's position or angle is not finite (checked
   here, where they are written: nothing later in the step changes them). */
DEM_FN int dem__kick_drift(dem_system *s, double dt) {
    dem_particles *p = &s->p;
    double h = 0.5 * dt;
    dem_real z = 0;
    int i, k, rot = s->prm.rotation, n = p->n;
    /* the sum is 0 or NaN whatever its order: threads may split it */
    DEM__OMP(omp parallel for schedule(static) reduction(+: z) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) {
        if (dem__flag(p, i) == DEM_FREE) dem__kick(p, i, h, rot);
        p->x[i] += (dem_real)(dt * (double)p->vx[i]);
        p->y[i] += (dem_real)(dt * (double)p->vy[i]);
        if (rot) p->theta[i] += (dem_real)(dt * (double)p->omega[i]);
        z += dem__nan_unless_finite(p->x[i]) + dem__nan_unless_finite(p->y[i]) + dem__nan_unless_finite(p->theta[i]);
        dem__body_force(p, &s->prm, i);
    }
    for (k = 0; k < s->w.n; ++k) {
        dem__wall_kick(&s->w, k, h);
        s->w.px[k] += (dem_real)(dt * (double)s->w.vx[k]);
        s->w.py[k] += (dem_real)(dt * (double)s->w.vy[k]);
    }
    dem__wall_forces_clear(&s->w);
    return z != 0;
}

/* The damping of the free disks (damp = 1) and the second half kick, in one
   pass; 1 when a disk's velocity or force, or a wall's position, velocity
   or force, is not finite (the disks' positions: dem__kick_drift). */
DEM_FN int dem__kick_watch(dem_system *s, double dt, int damp) {
    dem_particles *p = &s->p;
    dem_walls *w = &s->w;
    double h = 0.5 * dt, al = s->prm.local_damping, ga = s->prm.viscous_damping;
    dem_real z = 0;
    int i, k, rot = s->prm.rotation, n = p->n;
    /* the sum is 0 or NaN whatever its order: threads may split it */
    DEM__OMP(omp parallel for schedule(static) reduction(+: z) if (n >= DEM__OMP_MIN))
    for (i = 0; i < n; ++i) {
        if (dem__flag(p, i) == DEM_FREE) {
            if (damp) dem__damp_one(p, i, al, ga, rot);
            dem__kick(p, i, h, rot);
        }
        z += dem__nan_unless_finite(p->vx[i]) + dem__nan_unless_finite(p->vy[i]) +
             dem__nan_unless_finite(p->omega[i]) + dem__nan_unless_finite(p->fx[i]) + dem__nan_unless_finite(p->fy[i]) +
             dem__nan_unless_finite(p->torque[i]);
    }
    for (k = 0; k < w->n; ++k) {
        dem__wall_kick(w, k, h);
        z += dem__nan_unless_finite(w->px[k]) + dem__nan_unless_finite(w->py[k]) +
             dem__nan_unless_finite(w->vx[k]) + dem__nan_unless_finite(w->vy[k]) +
             dem__nan_unless_finite(w->fx[k]) + dem__nan_unless_finite(w->fy[k]);
    }
    return z != 0;
}

/* One velocity Verlet step of dt:
     v += dt/2 F/m;  x += dt v;  F = F(x, v);  v += dt/2 F/m
   (and the same for theta, omega, torque, I, and force-driven walls);
   velocity-driven walls and DEM_FIXED disks move at their own velocity.
   The Verlet list is rebuilt first, at the present positions, when some disk
   or wall would end the step more than skin/2 from where it was at the last
   rebuild. Statuses, before anything moves (nothing changed):
     the views', DEM_ERR_BAD_PARAMS (s.prm changed to a bad value since
     dem_prepare), DEM_ERR_BAD_STEP, DEM_ERR_WORK_SIZE, DEM_ERR_NOT_PREPARED,
     DEM_ERR_UNSTABLE (dt above dem_critical_dt), DEM_ERR_NO_STABLE_STEP
     (dem_critical_dt underflows to 0), DEM_ERR_NON_FINITE and
     DEM_ERR_BLOW_UP (a disk or wall would move more than skin/2), and the
     rebuild's DEM_ERR_CAPACITY (contact list full), DEM_ERR_BAD_STATE,
     DEM_ERR_BAD_BOND;
   after moving (the step is taken, the state kept for inspection):
     DEM_ERR_NON_FINITE (a position, velocity or force is NaN or infinite),
     DEM_ERR_BLOW_UP (an overlap beyond the smaller radius),
     DEM_ERR_CAPACITY (more bonds broke than broken_list holds; all are
     marked broken and counted in n_broken, the state is consistent),
     DEM_ERR_BAD_BOND, DEM_ERR_NOT_PREPARED (a bond or contact entry was
     changed by hand to name no disk: it was skipped). */
DEM_FN int dem_step(dem_system *s, double dt) {
    dem__work wk;
    double v[DEM_STEP_VALUES];
    int moved_bad, st = dem__step_ready(s, dt, &wk);
    if (st) return st;
    if (s->prep.moved) return DEM_ERR_NOT_PREPARED; /* a dem_step_end is due */
    dem__step_maxima(s, &wk, dt, v);
    if ((st = dem__step_decide(s, &wk, v)) != DEM_OK) return st;
    moved_bad = dem__kick_drift(s, dt);
    st = dem__pair_forces(s, &wk, dt);
    if (dem__kick_watch(s, dt, dem__damping(&s->prm)) | moved_bad) st = DEM_ERR_NON_FINITE;
    s->t += dt;
    return st;
}

/* ---- the step in three parts, for sub-domains (see SUB-DOMAINS) ----------

   dem_step_begin, a max over the ranks of its values, dem_step_move, the
   ghosts' refresh from their owners, dem_step_end: on one system (no
   reduction, no ghosts) the three are dem_step to the bit. */

/* The start of a step of dt: dem_step's checks and the DEM_STEP_VALUES
   maxima v that decide the step (dem__step_maxima), over the disks this
   system owns; nothing is written. Statuses: dem_step's before anything
   moves but those of a rebuild (DEM_ERR_NOT_PREPARED also between
   dem_step_move and dem_step_end, as for dem_step). */
DEM_FN int dem_step_begin(dem_system *s, double dt, double *v) {
    dem__work wk;
    int st = dem__step_ready(s, dt, &wk);
    if (st) return st;
    if (s->prep.moved) return DEM_ERR_NOT_PREPARED;
    if (!v) return DEM_ERR_INVALID_ARGUMENT;
    dem__step_maxima(s, &wk, dt, v);
    return DEM_OK;
}

/* With the maxima v reduced over the ranks (each element's max): the rebuild
   when one is due, the first half kick and the drift. After it, refresh each
   ghost's x, y, theta, vx, vy and omega from its owner, then call
   dem_step_end. Statuses: dem_step's before anything moves (nothing
   changed; DEM_ERR_NOT_PREPARED also when a dem_step_end is due). */
DEM_FN int dem_step_move(dem_system *s, double dt, const double *v) {
    dem__work wk;
    int st = dem__step_ready(s, dt, &wk);
    if (st) return st;
    if (s->prep.moved) return DEM_ERR_NOT_PREPARED;
    if (!v) return DEM_ERR_INVALID_ARGUMENT;
    if ((st = dem__step_decide(s, &wk, v)) != DEM_OK) return st;
    s->prep.moved_bad = dem__kick_drift(s, dt);
    s->prep.moved = 1;
    s->prep.moved_dt = dt;
    return DEM_OK;
}

/* The rest of the step: the forces at the new positions, the second half
   kick, t += dt. Statuses: dem_step's after moving; DEM_ERR_NOT_PREPARED
   (nothing written) without a dem_step_move of this dt before it. */
DEM_FN int dem_step_end(dem_system *s, double dt) {
    dem__work wk;
    int st = dem__step_ready(s, dt, &wk);
    if (st) return st;
    if (!s->prep.moved || dt != s->prep.moved_dt) return DEM_ERR_NOT_PREPARED;
    s->prep.moved = 0;
    st = dem__pair_forces(s, &wk, dt);
    if (dem__kick_watch(s, dt, dem__damping(&s->prm)) | s->prep.moved_bad) st = DEM_ERR_NON_FINITE;
    s->t += dt;
    return st;
}

/* A contact list dem.h could have written: grouped by first disk in increasing order,
   each second body a later disk or a wall, each bond -1 or one joining the pair. */
DEM_FN int dem__list_valid(const dem_system *s) {
    int k, prev = 0;
    if (s->c.n < 0 || s->c.n > s->c.cap) return 0;
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], b = s->c.bond[k];
        if (a < prev || a >= s->p.n || c >= s->p.n || (c >= 0 && c <= a) || c < -s->w.n) return 0;
        if (b < -1 || b >= s->b.n || (b >= 0 && (c < 0 || !((s->b.i[b] == a && s->b.j[b] == c) ||
                                                           (s->b.i[b] == c && s->b.j[b] == a)))))
            return 0;
        if (!dem__finite((double)s->c.ut[k])) return 0;
        prev = a;
    }
    return 1;
}

/* 1 when dem_step_move, given the reduced maxima v, rebuilds the list (the
   step at which a sub-domain may change its disks: dem_domain_adopt), else 0. */
DEM_FN int dem_rebuild_due(const dem_system *s, const double *v) {
    double half;
    if (!s || !v) return 0;
    half = 0.5 * s->prm.skin;
    return v[2] == 0 && v[1] == v[1] && !(v[1] > half * half) && v[0] > half * half;
}

/* Bond k's tracked angle and direction (3 reals: phi, u_x, u_y; the state a
   step carries for it in s.work), for a bond that moves to another
   sub-domain with its disks. DEM_ERR_INVALID_ARGUMENT, DEM_ERR_WORK_SIZE. */
DEM_FN int dem_bond_track(const dem_system *s, int k, dem_real *track) {
    dem__work wk;
    int st;
    if (dem__check_views(s) || !track || k < 0 || k >= s->b.n) return DEM_ERR_INVALID_ARGUMENT;
    if ((st = dem__work_of(s, &wk)) != DEM_OK) return st;
    track[0] = wk.bphi[k]; track[1] = wk.bux[k]; track[2] = wk.buy[k];
    return DEM_OK;
}

/* A sub-domain whose disks, bonds and contact history the caller has just
   changed (disks that migrate in or out, ghosts that come and go), between
   dem_step_begin and dem_step_move of a step whose list rebuild is due
   (dem_rebuild_due), in place of dem_prepare (which would evaluate the
   forces afresh): every disk with its full state (forces and torques of the
   last evaluation included), every bond with both ends held (rest, ai, aj,
   broken, strength) and track[3 k .. 3 k + 2] its dem_bond_track (NULL: from
   the positions, as dem_prepare starts them), the contact list holding the
   tangential springs of the pairs held (in the new indices, grouped by first
   disk in increasing order, bond -1), s.work sized for the new counts.
   Nothing is evaluated; dem_step_move then rebuilds the list. Statuses,
   with nothing written (s as it was): dem_check's, DEM_ERR_NOT_PREPARED (a
   contact list dem.h would not write, or a dem_step_end due),
   DEM_ERR_BAD_STATE (a track value not finite). */
DEM_FN int dem_domain_adopt(dem_system *s, const dem_real *track) {
    dem__work wk;
    int st, k, i;
    if ((st = dem__check_all(s, 1, NULL)) != DEM_OK) return st;
    if (s->prep.moved || !dem__list_valid(s)) return DEM_ERR_NOT_PREPARED;
    if (track)
        for (k = 0; k < 3 * s->b.n; ++k)
            if (!dem__finite((double)track[k])) return DEM_ERR_BAD_STATE;
    s->prep.done = s->prep.moved = 0;
    dem__work_of(s, &wk);
    dem__bond_track_init(s, &wk);
    if (track)
        for (k = 0; k < s->b.n; ++k) { wk.bphi[k] = track[3 * k]; wk.bux[k] = track[3 * k + 1]; wk.buy[k] = track[3 * k + 2]; }
    for (i = 0; i < s->p.n; ++i) { wk.xref[i] = s->p.x[i]; wk.yref[i] = s->p.y[i]; }
    for (k = 0; k < s->w.n; ++k) { wk.wref[2 * k] = s->w.px[k]; wk.wref[2 * k + 1] = s->w.py[k]; }
#if DEM__THREADS
    memset(wk.own_first, 0, sizeof(int) * ((size_t)s->p.n + 1));
    for (k = 0; k < s->c.n; ++k) wk.own_first[s->c.i[k] + 1]++;
    for (k = 0; k < s->p.n; ++k) wk.own_first[k + 1] += wk.own_first[k];
    dem__own_build(s, &wk);
#endif
    s->prep.n = s->p.n; s->prep.nb = s->b.n; s->prep.nw = s->w.n; s->prep.cap = s->c.cap;
    s->prep.k = dem__stiffest(&s->prm); s->prep.kb = s->prm.bond_kb;
    if (dem__critical_dt(s, s->prep.k, s->prep.kb, &s->prep.dt_crit) != DEM_OK) s->prep.dt_crit = 0;
    s->prep.must_rebuild = 1;
    s->prep.done = 1;
    return DEM_OK;
}

/* The frame a sub-domain's neighbour grid needs before dem_prepare: box =
   -x_min, x_max, -y_min, y_max, r_max of this system's disks; reduce it
   (max) over the ranks into s.dom.box. DEM_ERR_INVALID_ARGUMENT, or
   DEM_ERR_BAD_STATE for a position that is not finite. */
DEM_FN int dem_domain_box(const dem_system *s, double *box) {
    if (dem__check_views(s) || !box) return DEM_ERR_INVALID_ARGUMENT;
    return dem__box(s, box);
}

/* ==== read-back ============================================================================= */

/* Energies, momenta and counters. Fails (DEM_ERR_BAD_BOND,
   DEM_ERR_NOT_PREPARED: a bond or contact entry naming no disk) with *out
   untouched. */
DEM_FN int dem_get_stats(const dem_system *s, dem_stats *out) {
    const dem_particles *p;
    dem_stats e;
    int i, k;
    if (dem__check_views(s) || !out) return DEM_ERR_INVALID_ARGUMENT;
    if (s->c.n < 0 || s->c.n > s->c.cap) return DEM_ERR_NOT_PREPARED;
    p = &s->p;
    memset(&e, 0, sizeof e);
    for (i = 0; i < p->n; ++i) {
        double m = (double)p->mass[i], vx = (double)p->vx[i], vy = (double)p->vy[i];
        e.kinetic += 0.5 * m * (vx * vx + vy * vy);
        e.rotational += 0.5 * (double)p->inertia[i] * (double)p->omega[i] * (double)p->omega[i];
        e.px += m * vx; e.py += m * vy;
        e.lz += m * ((double)p->x[i] * vy - (double)p->y[i] * vx) + (double)(p->inertia[i] * p->omega[i]);
    }
    for (k = 0; k < s->b.n; ++k) {
        dem_bond_state b;
        dem__bond_force f;
        int a = s->b.i[k], c = s->b.j[k];
        if (s->b.broken[k]) continue;
        if (a < 0 || a >= p->n || c < 0 || c >= p->n) return DEM_ERR_BAD_BOND;
        dem__bond_eval(s, NULL, k, a, c, &f, &b);
        e.bond += b.energy;
    }
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], bond = s->c.bond[k];
        dem__touch t;
        if (a < 0 || a >= p->n || c >= p->n || c < -s->w.n || bond >= s->b.n) return DEM_ERR_NOT_PREPARED;
        if (c >= 0 && bond >= 0 && !s->b.broken[bond]) continue;
        if (c < 0 ? dem__wall_touch(s, a, -1 - c, 0, &t) : dem__pair_touch(s, a, c, 0, &t))
            e.contact += 0.5 * s->prm.contact_kn * t.ov * t.ov +
                         0.5 * s->prm.contact_kt * (double)s->c.ut[k] * (double)s->c.ut[k];
    }
    e.total = e.kinetic + e.rotational + e.bond + e.contact;
    e.n_touching = s->n_touching; e.n_broken = s->n_broken; e.n_broken_total = s->n_broken_total;
    e.rebuilds = s->rebuilds; e.t = s->t;
    *out = e;
    return DEM_OK;
}

/* Public read-back of bond k (intact or not: the springs as if intact). */
DEM_FN int dem_bond_state_of(const dem_system *s, int k, dem_bond_state *out) {
    dem__bond_force f;
    int a, c;
    if (dem__check_views(s) || !out || k < 0 || k >= s->b.n) return DEM_ERR_INVALID_ARGUMENT;
    a = s->b.i[k]; c = s->b.j[k];
    if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n) return DEM_ERR_BAD_BOND;
    dem__bond_eval(s, NULL, k, a, c, &f, out);
    return DEM_OK;
}

/* ==== saving and restoring a run ==============================================================

   What a prepared system carries from step to step outside the caller's
   arrays: each disk's and wall's position at the last list rebuild, each
   bond's tracked angle and direction (the work block's state), and the
   counters t, n_broken, n_broken_total, n_touching, rebuilds. A host that
   saves this with all its arrays (positions, velocities, angles, forces and
   torques, bonds with rest, ai, aj and broken, walls with their positions,
   velocities and forces, the contact list with n, i, j, bond and ut) and
   restores both into a system built the same way continues the run to the
   bit: dem_state_load stands in for dem_prepare, which would rebuild the
   list and evaluate the forces afresh. The bytes are this build's memory
   (dem_real, byte order): read them back with the same build. */

#define DEM__STATE_TAG 0x44454d53u /* "DEMS" */
#define DEM__STATE_HEAD 72         /* tag, dem_real's size, seven counters, t */

/* Bytes of the state of a system of these counts (0 when a count is negative or the
   size would overflow). */
DEM_FN size_t dem_state_bytes(const dem_system *s) {
    size_t R = sizeof(dem_real), lim;
    if (!s || s->p.n < 0 || s->b.n < 0 || s->w.n < 0) return 0;
    lim = (SIZE_MAX - DEM__STATE_HEAD) / R / 8;
    if ((size_t)s->p.n > lim || (size_t)s->b.n > lim || (size_t)s->w.n > lim) return 0;
    return DEM__STATE_HEAD + R * (2 * (size_t)s->p.n + 2 * (size_t)s->w.n + 3 * (size_t)s->b.n);
}

DEM_FN void dem__state_put(unsigned char *p, int k, long long v) { memcpy(p + 8 * k, &v, sizeof v); }
DEM_FN long long dem__state_take(const unsigned char *p, int k) {
    long long v;
    memcpy(&v, p + 8 * k, sizeof v);
    return v;
}

/* The work block's state arrays in their order: xref, yref, wref, bphi, bux, buy. */
DEM_FN void dem__state_parts(const dem_system *s, const dem__work *wk, dem_real **part, size_t *count) {
    part[0] = wk->xref; part[1] = wk->yref; part[2] = wk->wref;
    part[3] = wk->bphi; part[4] = wk->bux; part[5] = wk->buy;
    count[0] = count[1] = (size_t)s->p.n;
    count[2] = 2 * (size_t)s->w.n;
    count[3] = count[4] = count[5] = (size_t)s->b.n;
}

/* Writes the state of a prepared system into buf (bytes >= dem_state_bytes(s)). The
   views' statuses, DEM_ERR_WORK_SIZE, DEM_ERR_NOT_PREPARED (no successful
   dem_prepare or dem_state_load for the present counts), DEM_ERR_CAPACITY (buf
   too short), DEM_ERR_INVALID_ARGUMENT (buf NULL); nothing is written on
   failure. */
DEM_FN int dem_state_save(const dem_system *s, void *buf, size_t bytes) {
    dem__work wk;
    unsigned char *p = (unsigned char *)buf;
    dem_real *part[6];
    size_t count[6], need, R = sizeof(dem_real);
    unsigned tag[2];
    int st, k;
    if ((st = dem__check_views(s)) != DEM_OK) return st;
    if ((st = dem__work_of(s, &wk)) != DEM_OK) return st;
    if (!s->prep.done || s->prep.n != s->p.n || s->prep.nb != s->b.n || s->prep.nw != s->w.n ||
        s->prep.cap != s->c.cap)
        return DEM_ERR_NOT_PREPARED;
    need = dem_state_bytes(s);
    if (!buf || need == 0) return DEM_ERR_INVALID_ARGUMENT;
    if (bytes < need) return DEM_ERR_CAPACITY;
    tag[0] = DEM__STATE_TAG; tag[1] = (unsigned)R;
    memcpy(p, tag, sizeof tag);
    dem__state_put(p + 8, 0, s->p.n); dem__state_put(p + 8, 1, s->b.n); dem__state_put(p + 8, 2, s->w.n);
    dem__state_put(p + 8, 3, s->n_broken); dem__state_put(p + 8, 4, s->n_broken_total);
    dem__state_put(p + 8, 5, s->n_touching); dem__state_put(p + 8, 6, s->rebuilds);
    memcpy(p + 64, &s->t, sizeof s->t);
    p += DEM__STATE_HEAD;
    dem__state_parts(s, &wk, part, count);
    for (k = 0; k < 6; ++k) {
        memcpy(p, part[k], R * count[k]);
        p += R * count[k];
    }
    return DEM_OK;
}

/* Restores a state dem_state_save wrote (bytes = dem_state_bytes(s)) into a system
   whose arrays already hold the saved ones (contact list and forces included), in
   place of dem_prepare: nothing is rebuilt or evaluated. Statuses: dem_check's
   (nothing written); DEM_ERR_INVALID_ARGUMENT when buf is NULL, its length is not
   dem_state_bytes(s), or it is not a state of this build and these counts;
   DEM_ERR_NOT_PREPARED when the contact list is not one dem.h writes;
   DEM_ERR_BAD_STATE when a saved position or angle is not finite. On failure
   nothing is written and the system is not prepared. */
DEM_FN int dem_state_load(dem_system *s, const void *buf, size_t bytes) {
    dem__work wk;
    const unsigned char *p = (const unsigned char *)buf, *q;
    dem_real *part[6], v;
    size_t count[6], R = sizeof(dem_real), e;
    unsigned tag[2];
    long long t7[7];
    double t;
    int st, k;
    if (s) s->prep.done = s->prep.moved = s->prep.must_rebuild = 0;
    if ((st = dem__check_all(s, 1, NULL)) != DEM_OK) return st;
    if (!buf || bytes != dem_state_bytes(s)) return DEM_ERR_INVALID_ARGUMENT;
    memcpy(tag, p, sizeof tag);
    for (k = 0; k < 7; ++k) t7[k] = dem__state_take(p + 8, k);
    memcpy(&t, p + 64, sizeof t);
    if (tag[0] != DEM__STATE_TAG || tag[1] != (unsigned)R || t7[0] != s->p.n || t7[1] != s->b.n ||
        t7[2] != s->w.n || t7[3] < 0 || t7[3] > s->b.n || t7[4] < 0 || t7[5] < 0 || t7[5] > INT_MAX ||
        t7[6] < 0 || !dem__finite(t))
        return DEM_ERR_INVALID_ARGUMENT;
    if (!dem__list_valid(s)) return DEM_ERR_NOT_PREPARED;
    dem__work_of(s, &wk);
    dem__state_parts(s, &wk, part, count);
    for (k = 0, q = p + DEM__STATE_HEAD; k < 6; q += R * count[k], ++k)
        for (e = 0; e < count[k]; ++e) {
            memcpy(&v, q + R * e, R);
            if (!dem__finite((double)v)) return DEM_ERR_BAD_STATE;
        }
    for (k = 0, q = p + DEM__STATE_HEAD; k < 6; q += R * count[k], ++k) memcpy(part[k], q, R * count[k]);
    for (k = s->b.n; k % DEM__BOND_BLOCK != 0; ++k) { wk.bphi[k] = 0; wk.bux[k] = 1; wk.buy[k] = 0; }
#if DEM__THREADS
    memset(wk.own_first, 0, sizeof(int) * ((size_t)s->p.n + 1));
    for (k = 0; k < s->c.n; ++k) wk.own_first[s->c.i[k] + 1]++;
    for (k = 0; k < s->p.n; ++k) wk.own_first[k + 1] += wk.own_first[k];
    dem__own_build(s, &wk);
#endif
    s->n_broken = (int)t7[3]; s->n_broken_total = (long)t7[4]; s->n_touching = (int)t7[5];
    s->rebuilds = (long)t7[6]; s->t = t;
    s->prep.n = s->p.n; s->prep.nb = s->b.n; s->prep.nw = s->w.n; s->prep.cap = s->c.cap;
    s->prep.k = dem__stiffest(&s->prm); s->prep.kb = s->prm.bond_kb;
    if (dem__critical_dt(s, s->prep.k, s->prep.kb, &s->prep.dt_crit) != DEM_OK) s->prep.dt_crit = 0;
    s->prep.done = 1;
    return DEM_OK;
}

/* ==== the random dense packing ================================================================

   It runs the mechanics above, so it comes after them. */

DEM_FN int dem__pack_n_ok(int n) { return n >= 1 && n <= (INT_MAX - 64) / 6; }
DEM_FN int dem__pack_cap(int n) { return 6 * n + 64; }

/* The packer's scratch: per disk vx, vy, theta, omega, fx, fy, torque, mass,
   inertia; four walls' px, py, nx, ny, vx, vy, fx, fy; the contact list
   (cap = 6n + 64); then the work block of its system. */
typedef struct dem__pack_layout {
    dem_real *disk[9], *wall[8], *ut;
    int *ci, *cj, *cbond;
    void *work;
    size_t work_bytes;
} dem__pack_layout;

DEM_FN size_t dem__pack_plan(int n, void *base, dem__pack_layout *L) {
    size_t off = 0, at_disk[9], at_wall[8], at_ut, at_i, at_j, at_b, at_work, sys;
    int ok = 1, k, cap;
    if (!dem__pack_n_ok(n)) return 0;
    cap = dem__pack_cap(n);
    for (k = 0; k < 9; ++k) at_disk[k] = dem__carve(&off, (size_t)n, sizeof(dem_real), &ok);
    for (k = 0; k < 8; ++k) at_wall[k] = dem__carve(&off, 4, sizeof(dem_real), &ok);
    at_ut = dem__carve(&off, (size_t)cap, sizeof(dem_real), &ok);
    at_i = dem__carve(&off, (size_t)cap, sizeof(int), &ok);
    at_j = dem__carve(&off, (size_t)cap, sizeof(int), &ok);
    at_b = dem__carve(&off, (size_t)cap, sizeof(int), &ok);
    sys = dem__plan(n, 0, 4, cap, NULL, NULL);
    at_work = dem__carve(&off, sys, 1, &ok);
    if (!ok || !sys) return 0;
    if (base && L) {
        char *b = (char *)base;
        for (k = 0; k < 9; ++k) L->disk[k] = (dem_real *)(void *)(b + at_disk[k]);
        for (k = 0; k < 8; ++k) L->wall[k] = (dem_real *)(void *)(b + at_wall[k]);
        L->ut = (dem_real *)(void *)(b + at_ut);
        L->ci = (int *)(void *)(b + at_i);
        L->cj = (int *)(void *)(b + at_j);
        L->cbond = (int *)(void *)(b + at_b);
        L->work = b + at_work;
        L->work_bytes = sys;
    }
    return off;
}

/* Bytes of scratch dem_random_pack needs for n disks (0 when n is out of
   range, 1 .. (INT_MAX - 64) / 6, or the size would overflow). */
DEM_FN size_t dem_pack_work_bytes(int n) { return dem__pack_plan(n, NULL, NULL); }

DEM_FN double dem__splitmix(unsigned long long *s) {
    unsigned long long z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0); /* [0, 1) */
}

/* The packer's system on its scratch: the disks x, y, r at rest, with unit
   density, and four frictionless walls on the box [0, W] x [0, H]. */
DEM_FN void dem__pack_system(dem_system *s, const dem__pack_layout *L, int n, dem_real *x, dem_real *y,
                             dem_real *r, double W, double H, double *mmean) {
    dem_real *m = L->disk[7], *in = L->disk[8];
    dem_real *px = L->wall[0], *py = L->wall[1], *nx = L->wall[2], *ny = L->wall[3];
    int i, k;
    *s = dem_default_system();
    s->p.n = n; s->p.x = x; s->p.y = y; s->p.radius = r;
    s->p.vx = L->disk[0]; s->p.vy = L->disk[1]; s->p.theta = L->disk[2]; s->p.omega = L->disk[3];
    s->p.fx = L->disk[4]; s->p.fy = L->disk[5]; s->p.torque = L->disk[6];
    *mmean = 0;
    for (i = 0; i < n; ++i) {
        m[i] = (dem_real)(DEM__PI * (double)r[i] * (double)r[i]);
        in[i] = dem_disk_inertia(m[i], r[i]);
        *mmean += (double)(m[i] / (dem_real)n);
        s->p.vx[i] = s->p.vy[i] = s->p.theta[i] = s->p.omega[i] = 0;
    }
    s->p.mass = m; s->p.inertia = in;
    px[0] = 0; py[0] = 0; nx[0] = 0; ny[0] = 1;                 /* floor */
    px[1] = 0; py[1] = (dem_real)H; nx[1] = 0; ny[1] = -1;      /* roof */
    px[2] = 0; py[2] = 0; nx[2] = 1; ny[2] = 0;                 /* left */
    px[3] = (dem_real)W; py[3] = 0; nx[3] = -1; ny[3] = 0;      /* right */
    s->w.n = 4; s->w.px = px; s->w.py = py; s->w.nx = nx; s->w.ny = ny;
    s->w.vx = L->wall[4]; s->w.vy = L->wall[5]; s->w.fx = L->wall[6]; s->w.fy = L->wall[7];
    for (k = 0; k < 4; ++k) { s->w.vx[k] = s->w.vy[k] = s->w.fx[k] = s->w.fy[k] = 0; }
    s->c.cap = dem__pack_cap(n); s->c.n = 0;
    s->c.ut = L->ut; s->c.i = L->ci; s->c.j = L->cj; s->c.bond = L->cbond;
    s->work = L->work; s->work_bytes = L->work_bytes;
}

/* Writes centres x, y and radii r (n each) and the final box
   [box[0], box[2]] x [box[1], box[3]] (the walls' lines). Statuses:
   DEM_ERR_INVALID_ARGUMENT (bad spec, null pointer, a box that is not
   finite, a misaligned work block), DEM_ERR_TOO_LARGE (n above
   (INT_MAX - 64) / 6), DEM_ERR_WORK_SIZE, DEM_ERR_CAPACITY (the insertion or
   the internal contact list of 6n + 64 overflowed), DEM_ERR_BLOW_UP (a step
   moved a disk too far, or the packing did not settle within 4e6 steps: seen
   for radius ranges r_max / r_min of 100 and more), DEM_ERR_NON_FINITE (never
   expected); on a failure x, y, r hold no packing. Cost: at most 1e5 tries per
   disk of the insertion, each O(disks before it), then at most 4e6 dem_step
   calls of O(n) (their step, 0.1 of the critical one, shrinks with r_min: a
   wider range takes more of them; 300 disks, one core, -O2: 1.7 s for radii
   in [0.5, 1], 7.4 s for [0.1, 1], 44 s to the 4e6 steps for [0.01, 1]). */
DEM_FN int dem_random_pack(const dem_pack_spec *spec, dem_real *x, dem_real *y, dem_real *r, void *work,
                           size_t work_bytes, double box[4]) {
    dem_system s;
    dem__pack_layout L;
    unsigned long long seed;
    int n, i, k, st = DEM_OK, relax = 0;
    double us = 0, rm, area = 0, W, H, dt, dt_crit, mmean = 0, v, target, perim;
    if (!spec || !x || !y || !r || !box) return DEM_ERR_INVALID_ARGUMENT;
    n = spec->n;
    if (n < 1 || !(spec->r_min > 0) || !(spec->r_max >= spec->r_min) || !dem__finite(spec->r_max) ||
        !(spec->aspect > 0) || !dem__finite(spec->aspect))
        return DEM_ERR_INVALID_ARGUMENT;
    if (!dem__pack_n_ok(n)) return DEM_ERR_TOO_LARGE;
    if (!work || work_bytes < dem_pack_work_bytes(n)) return DEM_ERR_WORK_SIZE;
    if ((uintptr_t)work % DEM__ALIGN != 0) return DEM_ERR_INVALID_ARGUMENT;
    dem__pack_plan(n, work, &L);
    seed = spec->seed;
    for (i = 0; i < n; ++i) {
        r[i] = (dem_real)(spec->r_min + (spec->r_max - spec->r_min) * dem__splitmix(&seed));
        area += DEM__PI * (double)r[i] * (double)r[i];
    }
    rm = 0.5 * (spec->r_min + spec->r_max);
    W = sqrt(area / 0.25 * spec->aspect);
    H = area / 0.25 / W;
    if (W < 2.5 * spec->r_max) W = 2.5 * spec->r_max;
    if (H < 2.5 * spec->r_max) H = 2.5 * spec->r_max;
    /* a box that holds the disks at packing fraction 0.25 (else insertion could not end) */
    if (!(area > 0) || !dem__finite(area) || !dem__finite(W * H) || !(W <= dem__real_max()) ||
        !(H <= dem__real_max()))
        return DEM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < n; ++i) { /* random sequential insertion */
        int tries, ok = 0;
        for (tries = 0; tries < 100000 && !ok; ++tries) {
            double ri = (double)r[i], xi = ri + (W - 2 * ri) * dem__splitmix(&seed), yi = ri + (H - 2 * ri) * dem__splitmix(&seed);
            int j;
            ok = 1;
            for (j = 0; j < i && ok; ++j) {
                double dx = xi - (double)x[j], dy = yi - (double)y[j], c = ri + (double)r[j];
                if (dx * dx + dy * dy < c * c) ok = 0;
            }
            if (ok) { x[i] = (dem_real)xi; y[i] = (dem_real)yi; }
        }
        if (!ok) return DEM_ERR_CAPACITY;
    }
    dem__pack_system(&s, &L, n, x, y, r, W, H, &mmean);
    s.prm.contact_kn = mmean; s.prm.contact_kt = 0; s.prm.friction = 0; s.prm.wall_friction = 0;
    s.prm.restitution = 0.5; s.prm.local_damping = 0.3; s.prm.bond_kn = 0; s.prm.bond_ks = 0;
    s.prm.skin = 0.2 * spec->r_min;
    if ((st = dem_critical_dt(&s, &dt_crit)) != DEM_OK) return st;
    dt = 0.1 * dt_crit;
    v = 0.01 * rm;
    target = 1e-3 * s.prm.contact_kn;
    if ((st = dem_prepare(&s)) != DEM_OK) return st;
    for (k = 0; k < 4000000 && st == DEM_OK; ++k) {
        double wgap = (double)(s.w.px[3] - s.w.px[2]), hgap = (double)(s.w.py[1] - s.w.py[0]), pr, u;
        perim = 2 * (wgap + hgap);
        pr = (fabs((double)s.w.fy[0]) + fabs((double)s.w.fy[1]) + fabs((double)s.w.fx[2]) + fabs((double)s.w.fx[3])) / perim;
        /* servo: full speed while loose, slowing as the pressure nears the target,
           backing off above it */
        u = 1 - pr / target;
        if (u > 1) u = 1;
        if (u < -1) u = -1;
        /* the walls follow u with a lag of ten steps: a few stiff disks answer a
           wall's reversal within one step, and an instant servo then chatters */
        us += 0.1 * (u - us);
        s.w.vy[0] = (dem_real)(us * v * hgap / (wgap + hgap)); s.w.vy[1] = -s.w.vy[0];
        s.w.vx[2] = (dem_real)(us * v * wgap / (wgap + hgap)); s.w.vx[3] = -s.w.vx[2];
        if (k % 1000 == 0 && fabs(u) < 0.05) { /* at the target pressure and at rest: done */
            double ke = 0;
            for (i = 0; i < n; ++i)
                ke += 0.5 * (double)s.p.mass[i] *
                      ((double)s.p.vx[i] * (double)s.p.vx[i] + (double)s.p.vy[i] * (double)s.p.vy[i]);
            if (ke < 1e-10 * n * s.prm.contact_kn * rm * rm) { relax = 1; break; }
        }
        st = dem_step(&s, dt);
    }
    if (st == DEM_OK && !relax) st = DEM_ERR_BLOW_UP; /* never settled (not expected) */
    box[0] = (double)s.w.px[2]; box[1] = (double)s.w.py[0]; box[2] = (double)s.w.px[3]; box[3] = (double)s.w.py[1];
    return st;
}


/* ==== the random dense packing of spheres (3D) ================================================

   dem_pack3d_work_bytes(n)                                      scratch of the sphere packer
   dem_random_pack3d(&spec, x, y, z, r, work, work_bytes, box)   a jammed random packing

   The 3D sample builder, for a host whose spheres diffuse with coaldiff.h or move with
   dem_system3d. The spec is dem_pack_spec: n spheres, radii uniform in
   [r_min, r_max], the box [0, aspect L] x [0, L] x [0, L], the seed (SplitMix64:
   deterministic, no global state). Soft-sphere jamming (O'Hern, Silbert, Liu and Nagel
   2003), frictionless: the spheres are dropped at random, overlapping, into a box of
   packing fraction 0.66, and the energy of harmonic overlaps with each other and with the
   six walls, sum delta^2 / 2 (unit stiffness and masses), is minimised by FIRE (Bitzek et
   al. 2006: velocity mixing, a step that grows while the power F.v stays positive; half a
   step back and a restart when it turns negative). The box is then scaled, the positions
   with it, and the packing relaxed again, by the secant on the mean overlap of the
   contacts and by bisection across the unjamming point, until that mean overlap is within
   10% of 1e-3 r_mean (the window widens by 10% every 20 tries when a small sample's mean
   is noisy), the last relaxation to a largest net force of 2% of the contact force
   1e-3 r_mean (30% while the box is being found). The result is a jammed, frictionless,
   isotropic packing overlapping by about 1e-3 r_mean, as dem_random_pack's disks do:
   measured at 1:2, volume fraction 0.58 (400 spheres), 0.62 (3000) and 0.63 (2e4) as the
   share of the loose layers at the walls falls (random close packing: 0.64), 6.0 contacts
   per sphere that has any (the isostatic 2 x 3), 8% rattlers with none
   (tests/test_packings.c recomputes the overlaps and forces). Why not dynamics with
   servo-driven walls as in 2D: near jamming a damped simulation needs its walls far slower
   than sound and ~1e6 steps, where the minimiser reaches the same kind of force-balanced
   state at fixed volumes in ~1e4 iterations.
   Cost: O(n) per iteration (a cell grid and a Verlet list with a skin of 0.3 r_min, the
   spheres sorted by cell first), about 1e4 iterations in all, slowly rising with n: 1.4 s
   for 1083 spheres, 23 s for 8663, 1:2 (one core of a shared 2-vCPU VM). Work:
   3n doubles each for positions, velocities, forces and the positions at the last list
   build, n for the radii, 2 x (16 n + 64) ints for the list and 2n + 1 for the grid, about
   230 bytes per sphere. */

DEM_FN int dem__pack3d_n_ok(int n) { return n >= 1 && n <= (INT_MAX - 64) / 16; }
DEM_FN int dem__pack3d_cap(int n) { return 16 * n + 64; }

/* The sphere packer's scratch: positions, velocities, forces and the positions at the
   last list build (3n doubles each), the radii (n doubles), the Verlet list
   (cap = 16 n + 64 pairs), the grid's heads (n + 1 cells at most) and links (n). */
typedef struct dem__pack3d_layout {
    double *p, *v, *f, *p0, *rad;
    int *pi, *pj, *head, *next;
} dem__pack3d_layout;

DEM_FN size_t dem__pack3d_plan(int n, void *base, dem__pack3d_layout *L) {
    size_t off = 0, at[9], un;
    int ok = 1, k;
    if (!dem__pack3d_n_ok(n)) return 0;
    un = (size_t)n;
    for (k = 0; k < 4; ++k) at[k] = dem__carve(&off, 3 * un, sizeof(double), &ok);
    at[4] = dem__carve(&off, un, sizeof(double), &ok);
    at[5] = dem__carve(&off, (size_t)dem__pack3d_cap(n), sizeof(int), &ok);
    at[6] = dem__carve(&off, (size_t)dem__pack3d_cap(n), sizeof(int), &ok);
    at[7] = dem__carve(&off, un + 1, sizeof(int), &ok);
    at[8] = dem__carve(&off, un, sizeof(int), &ok);
    if (!ok) return 0;
    if (base && L) {
        char *b = (char *)base;
        L->p = (double *)(void *)(b + at[0]);
        L->v = (double *)(void *)(b + at[1]);
        L->f = (double *)(void *)(b + at[2]);
        L->p0 = (double *)(void *)(b + at[3]);
        L->rad = (double *)(void *)(b + at[4]);
        L->pi = (int *)(void *)(b + at[5]);
        L->pj = (int *)(void *)(b + at[6]);
        L->head = (int *)(void *)(b + at[7]);
        L->next = (int *)(void *)(b + at[8]);
    }
    return off;
}

/* Bytes of scratch dem_random_pack3d needs for n spheres (0 when n is out of range,
   1 .. (INT_MAX - 64) / 16, or the size would overflow). */
DEM_FN size_t dem_pack3d_work_bytes(int n) { return dem__pack3d_plan(n, NULL, NULL); }

/* The minimiser's state. */
typedef struct dem__pack3d {
    dem__pack3d_layout L;
    int n, npairs, cap, rebuilds;
    double box[3], cw[3], skin, rmax, fmax, dmean;
    int nc[3];
    long contacts;
} dem__pack3d;

/* The Verlet list: every pair closer than r_i + r_j + skin, from a grid of cells no
   smaller than 2 r_max + skin and no more than n + 1 of them. DEM_ERR_CAPACITY when the
   list would pass 16 n + 64 pairs. */
DEM_FN int dem__pack3d_ix(const dem__pack3d *P, double u, int c) {
    int k = (int)(u / P->cw[c]);
    return k < 0 ? 0 : k >= P->nc[c] ? P->nc[c] - 1 : k;
}

DEM_FN int dem__pack3d_cell(const dem__pack3d *P, const double *q) {
    return (dem__pack3d_ix(P, q[2], 2) * P->nc[1] + dem__pack3d_ix(P, q[1], 1)) * P->nc[0] + dem__pack3d_ix(P, q[0], 0);
}

/* The grid of the Verlet list: cells no smaller than 2 r_max + skin, at most n + 1 of
   them, the spheres linked per cell (head, next); *total the number of cells. */
DEM_FN void dem__pack3d_grid(dem__pack3d *P, int *total) {
    const double *p = P->L.p;
    int c, i, n = P->n;
    double w = 2 * P->rmax + P->skin;
    for (;;) {
        double cells = 1;
        for (c = 0; c < 3; ++c) {
            P->nc[c] = (int)(P->box[c] / w);
            if (P->nc[c] < 1) P->nc[c] = 1;
            cells *= P->nc[c];
        }
        if (cells <= n + 1) break;
        w *= 1.26;
    }
    *total = P->nc[0] * P->nc[1] * P->nc[2];
    for (c = 0; c < 3; ++c) P->cw[c] = P->box[c] / P->nc[c];
    for (c = 0; c < *total; ++c) P->L.head[c] = -1;
    for (i = n - 1; i >= 0; --i) { /* backwards: each cell's list in index order */
        int cell = dem__pack3d_cell(P, p + 3 * i);
        P->L.next[i] = P->L.head[cell];
        P->L.head[cell] = i;
    }
}

/* The Verlet list: every pair closer than r_i + r_j + skin. DEM_ERR_CAPACITY when the
   list would pass 16 n + 64 pairs. */
DEM_FN int dem__pack3d_list(dem__pack3d *P) {
    const double *p = P->L.p, *r = P->L.rad;
    int c, i, total, n = P->n, *nc = P->nc;
    dem__pack3d_grid(P, &total);
    P->npairs = 0;
    for (i = 0; i < n; ++i) {
        int ix[3], dx, dy, dz;
        for (c = 0; c < 3; ++c) ix[c] = dem__pack3d_ix(P, p[3 * i + c], c);
        for (dz = -1; dz <= 1; ++dz)
            for (dy = -1; dy <= 1; ++dy)
                for (dx = -1; dx <= 1; ++dx) {
                    int cx = ix[0] + dx, cy = ix[1] + dy, cz = ix[2] + dz, j;
                    if (cx < 0 || cy < 0 || cz < 0 || cx >= nc[0] || cy >= nc[1] || cz >= nc[2]) continue;
                    for (j = P->L.head[(cz * nc[1] + cy) * nc[0] + cx]; j >= 0; j = P->L.next[j]) {
                        double ex, ey, ez, cut;
                        if (j <= i) continue;
                        ex = p[3 * j] - p[3 * i];
                        ey = p[3 * j + 1] - p[3 * i + 1];
                        ez = p[3 * j + 2] - p[3 * i + 2];
                        cut = r[i] + r[j] + P->skin;
                        if (ex * ex + ey * ey + ez * ez >= cut * cut) continue;
                        if (P->npairs >= P->cap) return DEM_ERR_CAPACITY;
                        P->L.pi[P->npairs] = i;
                        P->L.pj[P->npairs++] = j;
                    }
                }
    }
    memcpy(P->L.p0, p, sizeof(double) * 3 * (size_t)n);
    P->rebuilds++;
    return DEM_OK;
}

/* Forces of the harmonic overlaps (unit stiffness) between the listed pairs and with the
   six walls; P->fmax the largest net force, P->dmean the mean overlap of the contacts. */
DEM_FN void dem__pack3d_forces(dem__pack3d *P) {
    const double *p = P->L.p, *r = P->L.rad;
    double *f = P->L.f, sum = 0, fm2 = 0;
    long nct = 0;
    int i, k, c, n = P->n;
    memset(f, 0, sizeof(double) * 3 * (size_t)n);
    for (k = 0; k < P->npairs; ++k) {
        int a = P->L.pi[k], b = P->L.pj[k];
        double e[3], d2 = 0, d, ov;
        for (c = 0; c < 3; ++c) {
            e[c] = p[3 * b + c] - p[3 * a + c];
            d2 += e[c] * e[c];
        }
        ov = r[a] + r[b];
        if (d2 >= ov * ov) continue;
        d = sqrt(d2);
        ov -= d;
        sum += ov;
        ++nct;
        if (d > 0)
            for (c = 0; c < 3; ++c) {
                double fc = ov * e[c] / d;
                f[3 * a + c] -= fc;
                f[3 * b + c] += fc;
            }
        else
            f[3 * b] += ov; /* coincident centres: push apart along x */
    }
    for (i = 0; i < n; ++i) {
        double g2 = 0;
        for (c = 0; c < 3; ++c) {
            double lo = r[i] - p[3 * i + c], hi = p[3 * i + c] + r[i] - P->box[c];
            if (lo > 0) { f[3 * i + c] += lo; sum += lo; ++nct; }
            if (hi > 0) { f[3 * i + c] -= hi; sum += hi; ++nct; }
            g2 += f[3 * i + c] * f[3 * i + c];
        }
        if (g2 > fm2) fm2 = g2;
    }
    P->fmax = sqrt(fm2);
    P->contacts = nct;
    P->dmean = nct ? sum / (double)nct : 0;
}

/* Puts the spheres in the order of the list's grid (a counting sort by cell), so that
   neighbours sit near each other in memory; v, f and p0 serve as scratch. */
DEM_FN void dem__pack3d_sort(dem__pack3d *P) {
    double *p = P->L.p, *r = P->L.rad, *tp = P->L.v, *tr = P->L.p0;
    int i, c, k = 0, cell, total;
    dem__pack3d_grid(P, &total);
    for (cell = 0; cell < total; ++cell) /* the cells' lists hold each sphere once */
        for (i = P->L.head[cell]; i >= 0; i = P->L.next[i]) {
            for (c = 0; c < 3; ++c) tp[3 * k + c] = p[3 * i + c];
            tr[k++] = r[i];
        }
    memcpy(p, tp, sizeof(double) * 3 * (size_t)P->n);
    memcpy(r, tr, sizeof(double) * (size_t)P->n);
}

/* FIRE from rest to max |F_i| <= ftol (or *budget iterations, which it counts down):
   DEM_OK, DEM_ERR_CAPACITY (list), DEM_ERR_NON_FINITE, DEM_ERR_BLOW_UP (budget spent).
   The list is rebuilt when a sphere has moved half the skin since the last build. */
DEM_FN int dem__pack3d_relax(dem__pack3d *P, double ftol, long *budget) {
    double *p = P->L.p, *v = P->L.v, *f = P->L.f, *q = P->L.p0, dt = 0.05, alpha = 0.1, lim;
    const double dt_max = 0.5, dt_min = 1e-3;
    int i, st, npos = 0, n3 = 3 * P->n, stale = 0;
    memset(v, 0, sizeof(double) * (size_t)n3);
    if ((st = dem__pack3d_list(P)) != DEM_OK) return st;
    lim = 0.25 * P->skin * P->skin;
    for (;;) {
        double pw = 0, vv = 0, ff = 0, mix;
        if (stale && (st = dem__pack3d_list(P)) != DEM_OK) return st;
        dem__pack3d_forces(P);
        if (!dem__finite(P->fmax)) return DEM_ERR_NON_FINITE;
        if (P->fmax <= ftol) return DEM_OK;
        if (--*budget < 0) return DEM_ERR_BLOW_UP;
        for (i = 0; i < n3; ++i) pw += f[i] * v[i];
        if (pw > 0) {
            if (++npos > 5) {
                dt = dt * 1.1 < dt_max ? dt * 1.1 : dt_max;
                alpha *= 0.99;
            }
            for (i = 0; i < n3; ++i) {
                v[i] += dt * f[i];
                vv += v[i] * v[i];
                ff += f[i] * f[i];
            }
        } else { /* uphill: half a step back, stop, restart slower */
            npos = 0;
            dt = dt * 0.5 > dt_min ? dt * 0.5 : dt_min;
            alpha = 0.1;
            for (i = 0; i < n3; ++i) {
                p[i] -= 0.5 * dt * v[i];
                v[i] = dt * f[i];
                vv += v[i] * v[i];
                ff += f[i] * f[i];
            }
        }
        mix = ff > 0 ? alpha * sqrt(vv / ff) : 0;
        stale = 0;
        for (i = 0; i < n3; i += 3) {
            double e0, e1, e2;
            v[i] = (1 - alpha) * v[i] + mix * f[i];
            v[i + 1] = (1 - alpha) * v[i + 1] + mix * f[i + 1];
            v[i + 2] = (1 - alpha) * v[i + 2] + mix * f[i + 2];
            p[i] += dt * v[i];
            p[i + 1] += dt * v[i + 1];
            p[i + 2] += dt * v[i + 2];
            e0 = p[i] - q[i]; e1 = p[i + 1] - q[i + 1]; e2 = p[i + 2] - q[i + 2];
            if (e0 * e0 + e1 * e1 + e2 * e2 > lim) stale = 1;
        }
    }
}

/* Writes centres x, y, z and radii r (n each) and the final box
   [box[0], box[3]] x [box[1], box[4]] x [box[2], box[5]] (box[0..2] = 0). Statuses:
   DEM_ERR_INVALID_ARGUMENT (bad spec, null pointer, a misaligned work block),
   DEM_ERR_TOO_LARGE (n above (INT_MAX - 64) / 16), DEM_ERR_WORK_SIZE, DEM_ERR_CAPACITY
   (the Verlet list of 16 n + 64 pairs overflowed: radius ratios far beyond 1:10),
   DEM_ERR_NON_FINITE / DEM_ERR_BLOW_UP (the minimiser diverged or did not settle in
   5e5 iterations: not expected); on a failure x, y, z, r hold no packing. */
DEM_FN int dem_random_pack3d(const dem_pack_spec *spec, dem_real *x, dem_real *y, dem_real *z, dem_real *r,
                             void *work, size_t work_bytes, double box[6]) {
    dem__pack3d P;
    unsigned long long seed;
    double vol = 0, rmean, L, s = 1, target, s_dense = 0, s_loose = 0, s_prev = 0, d_prev = 0, shrink = 0.01;
    long budget = 500000;
    int i, c, it, st = DEM_OK, have_prev = 0, done = 0, tight = 0;
    if (!spec || !x || !y || !z || !r || !box) return DEM_ERR_INVALID_ARGUMENT;
    if (spec->n < 1 || !(spec->r_min > 0) || !(spec->r_max >= spec->r_min) || !dem__finite(spec->r_max) ||
        !(spec->aspect > 0) || !dem__finite(spec->aspect))
        return DEM_ERR_INVALID_ARGUMENT;
    if (!dem__pack3d_n_ok(spec->n)) return DEM_ERR_TOO_LARGE;
    if (!work || work_bytes < dem_pack3d_work_bytes(spec->n)) return DEM_ERR_WORK_SIZE;
    if ((uintptr_t)work % DEM__ALIGN != 0) return DEM_ERR_INVALID_ARGUMENT;
    memset(&P, 0, sizeof P);
    dem__pack3d_plan(spec->n, work, &P.L);
    P.n = spec->n;
    P.cap = dem__pack3d_cap(spec->n);
    P.rmax = spec->r_max;
    P.skin = 0.3 * spec->r_min;
    seed = spec->seed;
    for (i = 0; i < P.n; ++i) {
        P.L.rad[i] = spec->r_min + (spec->r_max - spec->r_min) * dem__splitmix(&seed);
        vol += 4.0 / 3.0 * DEM__PI * P.L.rad[i] * P.L.rad[i] * P.L.rad[i];
    }
    rmean = 0.5 * (spec->r_min + spec->r_max);
    L = cbrt(vol / 0.66 / spec->aspect);
    P.box[0] = spec->aspect * L;
    P.box[1] = P.box[2] = L;
    for (c = 0; c < 3; ++c)
        if (P.box[c] < 2.5 * spec->r_max) P.box[c] = 2.5 * spec->r_max;
    if (!(vol > 0) || !dem__finite(vol) || !dem__finite(P.box[0] * P.box[1] * P.box[2]) ||
        !(P.box[0] <= dem__real_max()) || !(P.box[1] <= dem__real_max()))
        return DEM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < P.n; ++i)
        for (c = 0; c < 3; ++c) P.L.p[3 * i + c] = P.L.rad[i] + (P.box[c] - 2 * P.L.rad[i]) * dem__splitmix(&seed);
    dem__pack3d_sort(&P);
    target = 1e-3 * rmean;
    for (it = 0; it < 100; ++it) {
        double s_new, win = 0.1 * (1 + it / 20); /* the window widens if the overlap is noisy */
        int jammed;
        /* a loose force tolerance while the box is being found, the tight one at the end */
        if ((st = dem__pack3d_relax(&P, (tight ? 0.02 : 0.3) * target, &budget)) != DEM_OK) return st;
        jammed = P.dmean >= 0.1 * target;
        if (jammed && fabs(P.dmean / target - 1) < win) {
            if (tight) { done = 1; break; }
            tight = 1;
            s_dense = s_loose = 0; /* the tight relaxation may move the state: a fresh bracket */
            continue;
        }
        tight = 0;
        if (P.dmean > target) s_dense = s; /* the answer lies between s_dense and s_loose */
        else s_loose = s;
        if (s_dense > 0 && s_loose > 0 && !(s_loose - s_dense > 1e-9 * s)) s_dense = s_loose = 0;
        if (jammed && have_prev && P.dmean != d_prev) /* secant on the mean overlap */
            s_new = s + (P.dmean - target) * (s - s_prev) / (d_prev - P.dmean);
        else if (jammed) /* the affine estimate: d(overlap) / d(ln s) = -2 r_mean */
            s_new = s * (1 + (P.dmean - target) / (2 * rmean));
        else { /* loose: shrink by 1%, 2%, 4% ... up to 10% */
            s_new = s * (1 - shrink);
            shrink = shrink * 2 < 0.1 ? shrink * 2 : 0.1;
        }
        if (jammed) { s_prev = s; d_prev = P.dmean; have_prev = 1; shrink = 0.01; }
        if ((s_dense > 0 && !(s_new > s_dense)) || (s_loose > 0 && !(s_new < s_loose)))
            s_new = s_dense > 0 && s_loose > 0 ? 0.5 * (s_dense + s_loose) : s_dense > 0 ? 1.01 * s_dense : (1 - shrink) * s_loose;
        for (i = 0; i < 3 * P.n; ++i) P.L.p[i] *= s_new / s;
        for (c = 0; c < 3; ++c) P.box[c] *= s_new / s;
        s = s_new;
    }
    if (!done) return DEM_ERR_BLOW_UP;
    for (i = 0; i < P.n; ++i) {
        x[i] = (dem_real)P.L.p[3 * i];
        y[i] = (dem_real)P.L.p[3 * i + 1];
        z[i] = (dem_real)P.L.p[3 * i + 2];
        r[i] = (dem_real)P.L.rad[i];
    }
    for (c = 0; c < 3; ++c) {
        box[c] = 0;
        box[3 + c] = P.box[c];
    }
    return DEM_OK;
}

/* ==== 3D: bonded spheres ==========================================================================

   The 3D mechanics (see SPHERES IN 3D above). Every 3D name is its 2D
   counterpart's with "3d" at the end (dem_system3d, dem_step3d), as
   dem_random_pack3d: one prefix (dem_) for the whole header, and a 2D host
   moving to 3D appends 3d to the calls it knows. The statuses are the 2D
   ones. */

/* lattice types */
enum { DEM_FCC3D = 0, DEM_HCP3D = 1 };
/* reals per bond in dem_bonds3d.frame (dem_bonds_init3d writes them) */
#define DEM_BOND_FRAME3D 10

/* A block of a close-packed lattice (see THE 3D LATTICES above). */
typedef struct dem_lattice3d {
    int type;               /* DEM_FCC3D or DEM_HCP3D */
    int nx, ny, nz;         /* unit cells along x, y, z, each >= 1 */
    dem_real radius;        /* sphere radius r > 0, m (nearest neighbours 2 r apart) */
} dem_lattice3d;

typedef struct dem_spheres3d {
    int n;                            /* number of spheres */
    dem_real *x, *y, *z;              /* centre, m */
    dem_real *vx, *vy, *vz;           /* velocity, m/s */
    dem_real *qw, *qx, *qy, *qz;      /* orientation, a unit quaternion (body to world) */
    dem_real *wx, *wy, *wz;           /* angular velocity in the world frame, rad/s */
    dem_real *fx, *fy, *fz;           /* force of the last evaluation, N */
    dem_real *tx, *ty, *tz;           /* torque of the last evaluation, N m */
    const dem_real *radius;           /* m, > 0 */
    const dem_real *mass;             /* kg, > 0 */
    const dem_real *inertia;          /* kg m^2, > 0; a solid sphere has 2 m r^2 / 5 */
    const unsigned char *flag;        /* DEM_FREE / DEM_FIXED; NULL: all free */
    const dem_real *fx_ext, *fy_ext, *fz_ext; /* optional external force, N; NULL: none */
    const dem_real *tx_ext, *ty_ext, *tz_ext; /* optional external torque, N m; NULL: none */
} dem_spheres3d;

typedef struct dem_bonds3d {
    int n;                            /* number of bonds */
    const int *i, *j;                 /* the two spheres of each bond */
    dem_real *rest;                   /* rest length d0, m (dem_bonds_init3d) */
    dem_real *frame;                  /* DEM_BOND_FRAME3D reals per bond (dem_bonds_init3d):
                                         the bond direction in i's and in j's body frame, and
                                         the quaternion conj(q_j) q_i at bonding */
    unsigned char *broken;            /* 0 intact, 1 broken; never set back by dem.h */
    const dem_real *strength;         /* per-bond factor on both strengths (> 0); NULL: all 1 */
} dem_bonds3d;

typedef struct dem_walls3d {
    int n;                            /* number of plane walls */
    dem_real *px, *py, *pz;           /* a point of the plane, m (moves with the wall) */
    const dem_real *nx, *ny, *nz;     /* unit normal pointing into the spheres' side */
    dem_real *vx, *vy, *vz;           /* velocity, m/s (given, or integrated when force-driven) */
    const unsigned char *mode;        /* DEM_WALL_VELOCITY / DEM_WALL_FORCE; NULL: all velocity */
    const dem_real *mass;             /* kg, force-driven walls only */
    const dem_real *fext_x, *fext_y, *fext_z; /* applied force, N, force-driven walls only */
    dem_real *fx, *fy, *fz;           /* read back: the force the spheres exert on the wall, N */
} dem_walls3d;

/* The Verlet list and its history, as dem_contacts: j >= 0 a sphere (i < j),
   j < 0 wall -1 - j; written by dem.h only. */
typedef struct dem_contacts3d {
    int n, cap;                       /* entries in use, capacity of the arrays */
    int *i, *j;                       /* the pair */
    int *bond;                        /* the bond joining the pair, or -1 */
    dem_real *utx, *uty, *utz;        /* tangential spring displacement, m (0 when apart) */
} dem_contacts3d;

typedef struct dem_params3d {
    double contact_kn;       /* normal contact spring, N/m */
    double contact_kt;       /* tangential contact spring, N/m */
    double restitution;      /* e in (0, 1], the dashpot of the 2D law */
    double friction;         /* Coulomb coefficient between spheres, >= 0 */
    double wall_friction;    /* Coulomb coefficient between spheres and walls, >= 0 */
    double bond_kn;          /* bond normal spring, N/m */
    double bond_ks;          /* bond shear spring, N/m */
    double bond_kt;          /* bond twisting spring, N m/rad */
    double bond_kb;          /* bond bending spring, N m/rad */
    double bond_lambda;      /* bond radius R_b = lambda min(r_i, r_j), dimensionless, > 0 */
    double bond_tensile_strength; /* Pa; HUGE_VAL: never */
    double bond_shear_strength;   /* Pa; HUGE_VAL: never */
    double local_damping;    /* Cundall's alpha in [0, 1), per component of force and torque */
    double viscous_damping;  /* gamma, 1/s: F -= gamma m v, torque -= gamma I omega */
    double gravity_x, gravity_y, gravity_z; /* body acceleration, m/s^2 */
    double skin;             /* Verlet skin, m, > 0 */
    int allow_large_dt;      /* 0: dem_step3d refuses a dt above dem_critical_dt3d; 1: takes it */
} dem_params3d;

/* What dem_prepare3d records for dem_step3d (copy it with the struct). */
typedef struct dem__prepared3d {
    int done, n, nb, nw, cap;
    double k, kr, dt_crit;
} dem__prepared3d;

typedef struct dem_system3d {
    dem_spheres3d p;
    dem_bonds3d b;
    dem_walls3d w;
    dem_contacts3d c;
    dem_params3d prm;
    void *work;              /* dem_work_bytes3d(&s) bytes, aligned to a double */
    size_t work_bytes;       /* its length */
    int *broken_list;        /* optional: bonds that broke in the last step (NULL: not listed) */
    int broken_cap;          /* capacity of broken_list */
    int n_broken;            /* bonds that broke in the last step (all counted, even past cap) */
    long n_broken_total;     /* since dem_prepare3d */
    int n_touching;          /* overlapping pairs (spheres and walls) at the last evaluation */
    long rebuilds;           /* Verlet list rebuilds since dem_prepare3d */
    double t;                /* time, s */
    dem__prepared3d prep;
} dem_system3d;

/* One bond: direction and length, tension fn (N, > 0 pulls the spheres
   together), the magnitudes of its shear force (N), twisting and bending
   moments (N m), the stresses of the strength criterion and its energy (J). */
typedef struct dem_bond_state3d {
    double nx, ny, nz, d;
    double fn, fs, mt, mb;
    double sigma, tau;
    double energy;
} dem_bond_state3d;

/* Everything a host reads back (dem_get_stats3d). */
typedef struct dem_stats3d {
    double kinetic;          /* sum m |v|^2 / 2, J */
    double rotational;       /* sum I |omega|^2 / 2, J */
    double bond;             /* the intact bonds' springs, J */
    double contact;          /* kn overlap^2 / 2 + kt |ut|^2 / 2 over touching pairs, J */
    double total;            /* the four above */
    double px, py, pz;       /* linear momentum, kg m/s */
    double lx, ly, lz;       /* angular momentum about the origin, sum m x cross v + I omega */
    int n_touching;
    int n_broken;
    long n_broken_total;
    long rebuilds;
    double t;
} dem_stats3d;

/* ---- defaults ---- */

/* As dem_default_params, in 3D: unit stiffnesses, e = 1, mu = 0.5, bonds of
   unit normal and shear stiffness, no twisting or bending spring,
   unbreakable, lambda = 1, no damping or gravity, skin 0.1 m. */
DEM_FN dem_params3d dem_default_params3d(void) {
    dem_params3d q;
    memset(&q, 0, sizeof q);
    q.contact_kn = 1; q.contact_kt = 1; q.restitution = 1;
    q.friction = 0.5; q.wall_friction = 0.5;
    q.bond_kn = 1; q.bond_ks = 1; q.bond_kt = 0; q.bond_kb = 0; q.bond_lambda = 1;
    q.bond_tensile_strength = HUGE_VAL; q.bond_shear_strength = HUGE_VAL;
    q.skin = 0.1;
    return q;
}

/* An empty system with dem_default_params3d(). */
DEM_FN dem_system3d dem_default_system3d(void) {
    dem_system3d s;
    memset(&s, 0, sizeof s);
    s.prm = dem_default_params3d();
    return s;
}

/* An FCC block of 4 x 4 x 8 cubic cells (512 spheres) of radius 1 m. */
DEM_FN dem_lattice3d dem_default_lattice3d(void) {
    dem_lattice3d L;
    memset(&L, 0, sizeof L);
    L.type = DEM_FCC3D; L.nx = 4; L.ny = 4; L.nz = 8; L.radius = 1;
    return L;
}

DEM_FN dem_real dem_sphere_inertia(dem_real m, dem_real r) { return (dem_real)0.4 * m * r * r; }

/* ---- small vector and quaternion helpers (double, a[3], q[4] = w, x, y, z) ---- */

DEM_FN double dem__dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
DEM_FN void dem__cross3(const double *a, const double *b, double *c) {
    double c0 = a[1] * b[2] - a[2] * b[1], c1 = a[2] * b[0] - a[0] * b[2], c2 = a[0] * b[1] - a[1] * b[0];
    c[0] = c0; c[1] = c1; c[2] = c2;
}
/* c = a b (Hamilton product) */
DEM_FN void dem__qmul(const double *a, const double *b, double *c) {
    double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    c[0] = w; c[1] = x; c[2] = y; c[3] = z;
}
DEM_FN void dem__qconj(const double *a, double *c) { c[0] = a[0]; c[1] = -a[1]; c[2] = -a[2]; c[3] = -a[3]; }
/* v' = q v conj(q) for a unit q: v + 2 w (u x v) + 2 u x (u x v) */
DEM_FN void dem__qrot(const double *q, const double *v, double *out) {
    double t[3], u[3], uu[3];
    u[0] = q[1]; u[1] = q[2]; u[2] = q[3];
    dem__cross3(u, v, t);
    dem__cross3(u, t, uu);
    out[0] = v[0] + 2 * (q[0] * t[0] + uu[0]);
    out[1] = v[1] + 2 * (q[0] * t[1] + uu[1]);
    out[2] = v[2] + 2 * (q[0] * t[2] + uu[2]);
}
DEM_FN void dem__q_of3d(const dem_spheres3d *p, int i, double *q) {
    q[0] = (double)p->qw[i]; q[1] = (double)p->qx[i]; q[2] = (double)p->qy[i]; q[3] = (double)p->qz[i];
}
DEM_FN void dem__x_of3d(const dem_spheres3d *p, int i, double *x) {
    x[0] = (double)p->x[i]; x[1] = (double)p->y[i]; x[2] = (double)p->z[i];
}
DEM_FN void dem__v_of3d(const dem_spheres3d *p, int i, double *v) {
    v[0] = (double)p->vx[i]; v[1] = (double)p->vy[i]; v[2] = (double)p->vz[i];
}
DEM_FN void dem__w_of3d(const dem_spheres3d *p, int i, double *w) {
    w[0] = (double)p->wx[i]; w[1] = (double)p->wy[i]; w[2] = (double)p->wz[i];
}
DEM_FN int dem__flag3d(const dem_spheres3d *p, int i) { return p->flag ? (int)p->flag[i] : DEM_FREE; }
DEM_FN int dem__wmode3d(const dem_walls3d *w, int k) { return w->mode ? (int)w->mode[k] : DEM_WALL_VELOCITY; }

/* ---- the lattices ----

   Both are built from a rectangular unit cell of 4 spheres (FCC: the cubic
   cell, edge sqrt(2) d; HCP: the orthohexagonal cell d x sqrt(3) d x
   2 sqrt(2/3) d), d = 2 r, so a sphere's index is 4 (cell) + basis and its
   neighbours lie in the 27 cells around its own: a distance test over those
   (108 candidates per basis sphere) finds the contacts once, and the links
   are counted from them in O(1) and written in O(n). */

DEM_FN void dem__lattice_cell3d(const dem_lattice3d *L, double *a, double *basis) {
    const double fcc[12] = {0, 0, 0, 0.5, 0.5, 0, 0.5, 0, 0.5, 0, 0.5, 0.5};
    const double hcp[12] = {0, 0, 0, 0.5, 0.5, 0, 0.5, 1.0 / 6.0, 0.5, 0, 2.0 / 3.0, 0.5};
    double d = 2 * (double)L->radius;
    if (L->type == DEM_FCC3D) {
        a[0] = a[1] = a[2] = sqrt(2.0) * d;
        memcpy(basis, fcc, sizeof fcc);
    } else {
        a[0] = d; a[1] = sqrt(3.0) * d; a[2] = 2 * sqrt(2.0 / 3.0) * d;
        memcpy(basis, hcp, sizeof hcp);
    }
}

DEM_FN int dem__lattice_valid3d(const dem_lattice3d *L) {
    double r, a[3], ext;
    double basis[12];
    int c;
    if (!L || (L->type != DEM_FCC3D && L->type != DEM_HCP3D) || L->nx < 1 || L->ny < 1 || L->nz < 1) return 0;
    r = (double)L->radius;
    if (!(r > 0) || !dem__finite(r)) return 0;
    dem__lattice_cell3d(L, a, basis);
    for (c = 0; c < 3; ++c) {
        ext = 2 * (a[c] * (double)(c == 0 ? L->nx : c == 1 ? L->ny : L->nz) + 2 * r);
        if (!(ext <= dem__real_max())) return 0;
    }
    return 1;
}

/* The centre of sphere (ix, iy, iz, b), offset by r so that the block's
   spheres lie in x, y, z >= 0. */
DEM_FN void dem__lattice_site3d(const dem_lattice3d *L, const double *a, const double *basis, int ix, int iy, int iz,
                                int b, double *x) {
    double r = (double)L->radius;
    x[0] = r + a[0] * ((double)ix + basis[3 * b]);
    x[1] = r + a[1] * ((double)iy + basis[3 * b + 1]);
    x[2] = r + a[2] * ((double)iz + basis[3 * b + 2]);
}

/* The lattice is the same about every cell, so the contacts of basis sphere
   b are a fixed list of (dx, dy, dz, b2): the neighbour's cell offset and
   basis sphere at distance d. Only those with a later index (cell offset
   (dz, dy, dx) after (0, 0, 0) in that order, or the same cell and b2 > b)
   are kept, so that each link is listed once with i < j. The list is in the
   scan order dz, dy, dx, b2; returns its length (at most 27 x 4). */
DEM_FN int dem__lattice_contacts3d(const dem_lattice3d *L, int b, int (*off)[4]) {
    double a[3], basis[12], d = 2 * (double)L->radius;
    int dx, dy, dz, b2, m = 0;
    dem__lattice_cell3d(L, a, basis);
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy)
            for (dx = -1; dx <= 1; ++dx)
                for (b2 = 0; b2 < 4; ++b2) {
                    int later = dz ? dz > 0 : dy ? dy > 0 : dx ? dx > 0 : b2 > b;
                    double e0 = a[0] * (dx + basis[3 * b2] - basis[3 * b]);
                    double e1 = a[1] * (dy + basis[3 * b2 + 1] - basis[3 * b + 1]);
                    double e2 = a[2] * (dz + basis[3 * b2 + 2] - basis[3 * b + 2]);
                    if (!later || fabs(sqrt(e0 * e0 + e1 * e1 + e2 * e2) - d) > 1e-9 * d) continue;
                    off[m][0] = dx; off[m][1] = dy; off[m][2] = dz; off[m][3] = b2;
                    ++m;
                }
    return m;
}

/* The block's links, in closed form: each contact (dx, dy, dz, b2) of each
   basis sphere joins the cells whose neighbour lies in the block,
   (nx - |dx|) (ny - |dy|) (nz - |dz|) of them. O(1) at any size. */
DEM_FN long long dem__lattice_link_count3d(const dem_lattice3d *L) {
    int off[108][4], b, k, m;
    long long nl = 0;
    for (b = 0; b < 4; ++b) {
        m = dem__lattice_contacts3d(L, b, off);
        for (k = 0; k < m; ++k) {
            long long cx = L->nx - abs(off[k][0]), cy = L->ny - abs(off[k][1]), cz = L->nz - abs(off[k][2]);
            if (cx > 0 && cy > 0 && cz > 0) nl += cx * cy * cz;
        }
    }
    return nl;
}

/* Writes the links, each i < j, in increasing i (a sphere's own in the
   contact list's order). */
DEM_FN void dem__lattice_links3d(const dem_lattice3d *L, int *li, int *lj) {
    int off[4][108][4], m[4], ix, iy, iz, b, k;
    long long n = 0;
    for (b = 0; b < 4; ++b) m[b] = dem__lattice_contacts3d(L, b, off[b]);
    for (iz = 0; iz < L->nz; ++iz)
        for (iy = 0; iy < L->ny; ++iy)
            for (ix = 0; ix < L->nx; ++ix)
                for (b = 0; b < 4; ++b) {
                    long long i = 4LL * (((long long)iz * L->ny + iy) * L->nx + ix) + b;
                    for (k = 0; k < m[b]; ++k) {
                        const int *o = off[b][k];
                        int jx = ix + o[0], jy = iy + o[1], jz = iz + o[2];
                        if (jx < 0 || jy < 0 || jz < 0 || jx >= L->nx || jy >= L->ny || jz >= L->nz) continue;
                        li[n] = (int)i;
                        lj[n] = (int)(4LL * (((long long)jz * L->ny + jy) * L->nx + jx) + o[3]);
                        ++n;
                    }
                }
}

/* Spheres and links of a lattice block: 4 nx ny nz spheres. */
DEM_FN int dem_lattice_counts3d(const dem_lattice3d *L, int *n_spheres, int *n_links) {
    double np;
    long long nl;
    if (!dem__lattice_valid3d(L)) return DEM_ERR_INVALID_ARGUMENT;
    np = 4.0 * (double)L->nx * (double)L->ny * (double)L->nz;
    if (np > (double)INT_MAX) return DEM_ERR_TOO_LARGE;
    nl = dem__lattice_link_count3d(L);
    if (nl > (long long)INT_MAX) return DEM_ERR_TOO_LARGE;
    if (n_spheres) *n_spheres = (int)np;
    if (n_links) *n_links = (int)nl;
    return DEM_OK;
}

/* Writes centres and links; DEM_ERR_CAPACITY, writing nothing, when a buffer is too small. */
DEM_FN int dem_lattice_build3d(const dem_lattice3d *L, dem_real *x, dem_real *y, dem_real *z, int cap_spheres,
                               int *li, int *lj, int cap_links) {
    double a[3], q[3];
    double basis[12];
    int np, nl, ix, iy, iz, b, p = 0;
    int st = dem_lattice_counts3d(L, &np, &nl);
    if (st) return st;
    if (!x || !y || !z || (nl > 0 && (!li || !lj))) return DEM_ERR_INVALID_ARGUMENT;
    if (cap_spheres < np || cap_links < nl) return DEM_ERR_CAPACITY;
    dem__lattice_cell3d(L, a, basis);
    for (iz = 0; iz < L->nz; ++iz)
        for (iy = 0; iy < L->ny; ++iy)
            for (ix = 0; ix < L->nx; ++ix)
                for (b = 0; b < 4; ++b, ++p) {
                    dem__lattice_site3d(L, a, basis, ix, iy, iz, b, q);
                    x[p] = (dem_real)q[0]; y[p] = (dem_real)q[1]; z[p] = (dem_real)q[2];
                }
    dem__lattice_links3d(L, li, lj);
    return DEM_OK;
}

/* The volume per sphere of the lattice (both: d^3 / sqrt(2), d = 2 r). */
DEM_FN double dem_lattice_site_volume3d(dem_real r) { double d = 2 * (double)r; return d * d * d / sqrt(2.0); }

/* ---- the cylindrical core ----

   A cylinder with its axis along z, cut from any packing in place (a lattice
   block, a random packing): the spheres whose centre is within radius of
   the axis (cx, cy) and in z0 <= z <= z1 are kept, in their order, with the
   links among them. */

typedef struct dem_cylinder3d {
    double cx, cy;          /* the axis, m */
    double radius;          /* > 0, m: centres within it are kept */
    double z0, z1;          /* z0 <= z1, m: the centres' range along the axis */
} dem_cylinder3d;

/* The laboratory core's shape, diameter : height = 1 : 2: radius 5 m and
   height 20 m about the z axis, from z = 0. */
DEM_FN dem_cylinder3d dem_default_cylinder3d(void) {
    dem_cylinder3d c;
    memset(&c, 0, sizeof c);
    c.cx = 0; c.cy = 0; c.radius = 5; c.z0 = 0; c.z1 = 20;
    return c;
}

/* The lattice block (type, sphere radius r) that holds a core of the
   cylinder c's radius and height (c.z1 - c.z0), and c moved onto the
   block's middle in x, y, from the block's first layer of centres
   (z0 = r). DEM_ERR_INVALID_ARGUMENT for a bad type, radius or cylinder;
   DEM_ERR_TOO_LARGE when the block's counts pass an int. */
DEM_FN int dem_core_lattice3d(int type, dem_real r, dem_cylinder3d *c, dem_lattice3d *L) {
    double a[3], basis[12], R, H, n[3];
    int k;
    if (!c || !L || (type != DEM_FCC3D && type != DEM_HCP3D) || !(r > 0) || !dem__finite((double)r)) return DEM_ERR_INVALID_ARGUMENT;
    R = c->radius; H = c->z1 - c->z0;
    if (!(R > 0) || !dem__finite(R) || !(H >= 0) || !dem__finite(H)) return DEM_ERR_INVALID_ARGUMENT;
    memset(L, 0, sizeof *L);
    L->type = type; L->radius = r; L->nx = L->ny = L->nz = 1;
    dem__lattice_cell3d(L, a, basis);
    /* the sites span a (n - 1/2) in x and y: 2 R plus a cell of margin on each side */
    n[0] = ceil((2 * R) / a[0]) + 2; n[1] = ceil((2 * R) / a[1]) + 2; n[2] = ceil(H / a[2] + 0.5);
    for (k = 0; k < 3; ++k)
        if (!(n[k] < 1e9)) return DEM_ERR_TOO_LARGE;
    L->nx = (int)n[0]; L->ny = (int)n[1]; L->nz = (int)n[2];
    if ((k = dem_lattice_counts3d(L, NULL, NULL)) != DEM_OK) return k;
    c->cx = (double)r + 0.5 * a[0] * ((double)L->nx - 0.5);
    c->cy = (double)r + 0.5 * a[1] * ((double)L->ny - 0.5);
    c->z1 = (double)r + H * (1 + 1e-12);
    c->z0 = (double)r * (1 - 1e-12);
    return DEM_OK;
}

DEM_FN int dem__in_cylinder3d(const dem_cylinder3d *c, double x, double y, double z) {
    double dx = x - c->cx, dy = y - c->cy;
    return dx * dx + dy * dy <= c->radius * c->radius && z >= c->z0 && z <= c->z1;
}

/* Keeps the spheres of x, y, z (n of them) inside the cylinder c, moved to
   the front in their order, and the links li, lj (nl) between kept spheres,
   renumbered (links with i < j keep i < j). map[p] (n entries, written) is
   sphere p's new index or -1, so that the caller can carry its own
   per-sphere arrays; *n_kept, *nl_kept the counts. Nothing is written on a
   failure (DEM_ERR_INVALID_ARGUMENT: a bad cylinder, a null pointer, a
   negative count, a link naming no sphere, a non-finite centre). */
DEM_FN int dem_cut_cylinder3d(const dem_cylinder3d *c, int n, dem_real *x, dem_real *y, dem_real *z, int nl, int *li,
                              int *lj, int *map, int *n_kept, int *nl_kept) {
    int p, k, m = 0, ml = 0;
    if (!c || n < 0 || nl < 0 || !n_kept || !nl_kept || (n > 0 && (!x || !y || !z || !map)) ||
        (nl > 0 && (!li || !lj)))
        return DEM_ERR_INVALID_ARGUMENT;
    if (!(c->radius > 0) || !dem__finite(c->radius) || !dem__finite(c->cx) || !dem__finite(c->cy) ||
        !dem__finite(c->z0) || !dem__finite(c->z1) || !(c->z1 >= c->z0))
        return DEM_ERR_INVALID_ARGUMENT;
    for (p = 0; p < n; ++p)
        if (!dem__finite((double)x[p]) || !dem__finite((double)y[p]) || !dem__finite((double)z[p]))
            return DEM_ERR_INVALID_ARGUMENT;
    for (k = 0; k < nl; ++k)
        if (li[k] < 0 || li[k] >= n || lj[k] < 0 || lj[k] >= n) return DEM_ERR_INVALID_ARGUMENT;
    for (p = 0; p < n; ++p) {
        if (!dem__in_cylinder3d(c, (double)x[p], (double)y[p], (double)z[p])) { map[p] = -1; continue; }
        map[p] = m;
        x[m] = x[p]; y[m] = y[p]; z[m] = z[p];
        ++m;
    }
    for (k = 0; k < nl; ++k) {
        int a = map[li[k]], b = map[lj[k]];
        if (a < 0 || b < 0) continue;
        li[ml] = a; lj[ml] = b;
        ++ml;
    }
    *n_kept = m; *nl_kept = ml;
    return DEM_OK;
}

/* ---- work memory ---- */

typedef struct dem__work3d {
    int *cell_start, *cell_list;   /* the grid (scratch of a rebuild) */
    int *bond_start, *bond_adj;    /* each sphere's bonds (prepared; scratch of dem_check3d) */
    int *old_start;                /* the old list's entries per sphere (scratch of a rebuild) */
    int *ni, *nj, *nbond;          /* the list under construction (scratch of a rebuild) */
    dem_real *nut;                 /* its tangential springs, 3 per entry */
    dem_real *xref;                /* spheres' positions at the last rebuild, 3 per sphere (state) */
    dem_real *wref;                /* walls' points at the last rebuild, 3 per wall (state) */
    int *cell_of;                  /* each sphere's cell (scratch of a rebuild) */
    size_t ncells_max;
} dem__work3d;

DEM_FN size_t dem__plan3d(int n, int nb, int nw, int cap, void *base, dem__work3d *wk) {
    size_t off = 0, at[12], un, ucap, cells;
    const size_t I = sizeof(int), R = sizeof(dem_real);
    int ok = 1;
    if (n < 0 || nb < 0 || nw < 0 || cap < 0) return 0;
    un = (size_t)n; ucap = (size_t)cap;
    cells = dem__cells_max(n);
    at[0] = dem__carve(&off, cells + 1, I, &ok);
    at[1] = dem__carve(&off, un, I, &ok);
    at[2] = dem__carve(&off, un + 1, I, &ok);
    at[3] = dem__carve(&off, (size_t)nb, 2 * I, &ok);
    at[4] = dem__carve(&off, un + 1, I, &ok);
    at[5] = dem__carve(&off, ucap, I, &ok);
    at[6] = dem__carve(&off, ucap, I, &ok);
    at[7] = dem__carve(&off, ucap, I, &ok);
    at[8] = dem__carve(&off, ucap, 3 * R, &ok);
    at[9] = dem__carve(&off, un, 3 * R, &ok);
    at[10] = dem__carve(&off, (size_t)nw, 3 * R, &ok);
    at[11] = dem__carve(&off, un, I, &ok);
    if (!ok) return 0;
    if (base && wk) {
        char *b = (char *)base;
        wk->cell_start = (int *)(void *)(b + at[0]);
        wk->cell_list = (int *)(void *)(b + at[1]);
        wk->bond_start = (int *)(void *)(b + at[2]);
        wk->bond_adj = (int *)(void *)(b + at[3]);
        wk->old_start = (int *)(void *)(b + at[4]);
        wk->ni = (int *)(void *)(b + at[5]);
        wk->nj = (int *)(void *)(b + at[6]);
        wk->nbond = (int *)(void *)(b + at[7]);
        wk->nut = (dem_real *)(void *)(b + at[8]);
        wk->xref = (dem_real *)(void *)(b + at[9]);
        wk->wref = (dem_real *)(void *)(b + at[10]);
        wk->cell_of = (int *)(void *)(b + at[11]);
        wk->ncells_max = cells;
    }
    return off;
}

/* Bytes of s.work for the present counts (s.p.n, s.b.n, s.w.n, s.c.cap);
   0 when a count is negative or the size would overflow. */
DEM_FN size_t dem_work_bytes3d(const dem_system3d *s) {
    return s ? dem__plan3d(s->p.n, s->b.n, s->w.n, s->c.cap, NULL, NULL) : 0;
}

DEM_FN int dem__work_of3d(const dem_system3d *s, dem__work3d *wk) {
    size_t need = dem__plan3d(s->p.n, s->b.n, s->w.n, s->c.cap, NULL, NULL);
    if (!need || !s->work || s->work_bytes < need) return DEM_ERR_WORK_SIZE;
    if ((uintptr_t)s->work % DEM__ALIGN != 0) return DEM_ERR_INVALID_ARGUMENT;
    dem__plan3d(s->p.n, s->b.n, s->w.n, s->c.cap, s->work, wk);
    return DEM_OK;
}

/* ---- validation ---- */

DEM_FN int dem__check_views3d(const dem_system3d *s) {
    const dem_spheres3d *p;
    const dem_walls3d *w;
    if (!s) return DEM_ERR_INVALID_ARGUMENT;
    p = &s->p; w = &s->w;
    if (p->n < 0 || s->b.n < 0 || w->n < 0 || s->c.cap < 0) return DEM_ERR_INVALID_ARGUMENT;
    if (p->n > 0 && (!p->x || !p->y || !p->z || !p->vx || !p->vy || !p->vz || !p->qw || !p->qx || !p->qy ||
                     !p->qz || !p->wx || !p->wy || !p->wz || !p->fx || !p->fy || !p->fz || !p->tx || !p->ty ||
                     !p->tz || !p->radius || !p->mass || !p->inertia))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->b.n > 0 && (!s->b.i || !s->b.j || !s->b.rest || !s->b.frame || !s->b.broken))
        return DEM_ERR_INVALID_ARGUMENT;
    if (w->n > 0 && (!w->px || !w->py || !w->pz || !w->nx || !w->ny || !w->nz || !w->vx || !w->vy || !w->vz ||
                     !w->fx || !w->fy || !w->fz))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->c.cap > 0 && (!s->c.i || !s->c.j || !s->c.bond || !s->c.utx || !s->c.uty || !s->c.utz))
        return DEM_ERR_INVALID_ARGUMENT;
    if (s->broken_cap < 0 || (s->broken_cap > 0 && !s->broken_list)) return DEM_ERR_INVALID_ARGUMENT;
    return DEM_OK;
}

DEM_FN int dem__check_params3d(const dem_params3d *q) {
    double nonneg[10];
    int k;
    nonneg[0] = q->contact_kn; nonneg[1] = q->contact_kt; nonneg[2] = q->friction;
    nonneg[3] = q->wall_friction; nonneg[4] = q->bond_kn; nonneg[5] = q->bond_ks;
    nonneg[6] = q->bond_kt; nonneg[7] = q->bond_kb; nonneg[8] = q->viscous_damping; nonneg[9] = q->bond_lambda;
    for (k = 0; k < 10; ++k)
        if (!dem__finite(nonneg[k]) || nonneg[k] < 0) return DEM_ERR_BAD_PARAMS;
    if (!(q->restitution > 0 && q->restitution <= 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->local_damping >= 0 && q->local_damping < 1)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_tensile_strength > 0) || !(q->bond_shear_strength > 0)) return DEM_ERR_BAD_PARAMS;
    if (!(q->bond_lambda > 0)) return DEM_ERR_BAD_PARAMS;
    if (!dem__finite(q->gravity_x) || !dem__finite(q->gravity_y) || !dem__finite(q->gravity_z))
        return DEM_ERR_BAD_PARAMS;
    if (!(q->skin > 0) || !dem__finite(q->skin)) return DEM_ERR_BAD_PARAMS;
    if (q->allow_large_dt != 0 && q->allow_large_dt != 1) return DEM_ERR_BAD_PARAMS;
    return DEM_OK;
}

/* Sizes and flags (DEM_ERR_BAD_PARTICLE); a finite state, a unit quaternion
   (|q|^2 within 1e-6 of 1: float builds renormalise to about 1e-7) and a
   finite bounding box (DEM_ERR_BAD_STATE). */
DEM_FN int dem__check_spheres3d(const dem_system3d *s, long *where) {
    const dem_spheres3d *p = &s->p;
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    int k, c;
    for (k = 0; k < p->n; ++k) {
        int f = dem__flag3d(p, k);
        double x[3], v[3], w[3], q[4], qq;
        *where = k;
        if (!(p->radius[k] > 0) || !dem__finite((double)p->radius[k]) || !(p->mass[k] > 0) ||
            !dem__finite((double)p->mass[k]) || !(p->inertia[k] > 0) || !dem__finite((double)p->inertia[k]) ||
            (f != DEM_FREE && f != DEM_FIXED))
            return DEM_ERR_BAD_PARTICLE;
        dem__x_of3d(p, k, x); dem__v_of3d(p, k, v); dem__w_of3d(p, k, w); dem__q_of3d(p, k, q);
        for (c = 0; c < 3; ++c)
            if (!dem__finite(x[c]) || !dem__finite(v[c]) || !dem__finite(w[c])) return DEM_ERR_BAD_STATE;
        qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (!(fabs(qq - 1) <= 1e-6)) return DEM_ERR_BAD_STATE;
        if ((p->fx_ext && !dem__finite((double)p->fx_ext[k])) || (p->fy_ext && !dem__finite((double)p->fy_ext[k])) ||
            (p->fz_ext && !dem__finite((double)p->fz_ext[k])) || (p->tx_ext && !dem__finite((double)p->tx_ext[k])) ||
            (p->ty_ext && !dem__finite((double)p->ty_ext[k])) || (p->tz_ext && !dem__finite((double)p->tz_ext[k])))
            return DEM_ERR_BAD_STATE;
        for (c = 0; c < 3; ++c) {
            if (k == 0 || x[c] < lo[c]) lo[c] = x[c];
            if (k == 0 || x[c] > hi[c]) hi[c] = x[c];
            if (!dem__finite(hi[c] - lo[c])) return DEM_ERR_BAD_STATE;
        }
    }
    *where = -1;
    return DEM_OK;
}

DEM_FN int dem__check_bonds3d(const dem_system3d *s, int check_rest, long *where) {
    int k, c;
    for (k = 0; k < s->b.n; ++k) {
        int a = s->b.i[k], b = s->b.j[k];
        *where = k;
        if (a < 0 || a >= s->p.n || b < 0 || b >= s->p.n || a == b) return DEM_ERR_BAD_BOND;
        if (check_rest) {
            const dem_real *fr = s->b.frame + (size_t)DEM_BOND_FRAME3D * (size_t)k;
            if (!(s->b.rest[k] > 0) || !dem__finite((double)s->b.rest[k])) return DEM_ERR_BAD_BOND;
            for (c = 0; c < DEM_BOND_FRAME3D; ++c)
                if (!dem__finite((double)fr[c])) return DEM_ERR_BAD_BOND;
        }
        if (s->b.strength && (!(s->b.strength[k] > 0) || !dem__finite((double)s->b.strength[k])))
            return DEM_ERR_BAD_BOND;
    }
    *where = -1;
    return DEM_OK;
}

DEM_FN int dem__check_walls3d(const dem_system3d *s, long *where) {
    const dem_walls3d *w = &s->w;
    int k;
    for (k = 0; k < w->n; ++k) {
        double nn = (double)w->nx[k] * (double)w->nx[k] + (double)w->ny[k] * (double)w->ny[k] +
                    (double)w->nz[k] * (double)w->nz[k];
        int m = dem__wmode3d(w, k);
        *where = k;
        if (!(fabs(nn - 1) < 1e-6) || !dem__finite((double)w->px[k]) || !dem__finite((double)w->py[k]) ||
            !dem__finite((double)w->pz[k]) || !dem__finite((double)w->vx[k]) || !dem__finite((double)w->vy[k]) ||
            !dem__finite((double)w->vz[k]) || (m != DEM_WALL_VELOCITY && m != DEM_WALL_FORCE))
            return DEM_ERR_BAD_WALL;
        if (m == DEM_WALL_FORCE &&
            (!w->mass || !w->fext_x || !w->fext_y || !w->fext_z || !(w->mass[k] > 0) ||
             !dem__finite((double)w->mass[k]) || !dem__finite((double)w->fext_x[k]) ||
             !dem__finite((double)w->fext_y[k]) || !dem__finite((double)w->fext_z[k])))
            return DEM_ERR_BAD_WALL;
    }
    *where = -1;
    return DEM_OK;
}

/* Each sphere's bonds (both ends) by a counting sort: bond_start[i] ..
   bond_start[i + 1] - 1 index bond_adj, in bond order. Indices already checked. */
DEM_FN void dem__bond_csr3d(const dem_system3d *s, const dem__work3d *wk) {
    int n = s->p.n, k, a;
    int *start = wk->bond_start, *adj = wk->bond_adj;
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->b.n; ++k) { start[s->b.i[k] + 1]++; start[s->b.j[k] + 1]++; }
    for (a = 0; a < n; ++a) start[a + 1] += start[a];
    for (k = 0; k < s->b.n; ++k) { adj[start[s->b.i[k]]++] = k; adj[start[s->b.j[k]]++] = k; }
    for (a = n; a > 0; --a) start[a] = start[a - 1];
    start[0] = 0;
}

/* The same pair bonded twice: *where the lowest bond repeating an earlier one. */
DEM_FN int dem__check_duplicates3d(const dem_system3d *s, const dem__work3d *wk, long *where) {
    long first;
    dem__bond_csr3d(s, wk);
    first = dem__first_repeated_bond(s->p.n, s->b.i, s->b.j, wk->bond_start, wk->bond_adj, wk->cell_list);
    *where = first;
    return first < 0 ? DEM_OK : DEM_ERR_BAD_BOND;
}

DEM_FN int dem__check_all3d(const dem_system3d *s, int check_rest, long *where) {
    dem__work3d wk;
    long w = -1;
    int st = dem__check_views3d(s);
    if (st == DEM_OK) st = dem__work_of3d(s, &wk);
    if (st == DEM_OK) st = dem__check_params3d(&s->prm);
    if (st == DEM_OK) st = dem__check_spheres3d(s, &w);
    if (st == DEM_OK) st = dem__check_bonds3d(s, check_rest, &w);
    if (st == DEM_OK) st = dem__check_walls3d(s, &w);
    if (st == DEM_OK) st = dem__check_duplicates3d(s, &wk, &w);
    if (where) *where = st ? w : -1;
    return st;
}

/* Full validation, as dem_check: views, work block, parameters, spheres,
   bonds (rest lengths and frames included), walls, duplicate bonds; *where
   the offending sphere, bond or wall (-1: not at an index). Writes only the
   work block's scratch. */
DEM_FN int dem_check3d(const dem_system3d *s, long *where) { return dem__check_all3d(s, 1, where); }
/* dem_check3d without the rest lengths and frames dem_bonds_init3d writes. */
DEM_FN int dem_check_unbonded3d(const dem_system3d *s, long *where) { return dem__check_all3d(s, 0, where); }

/* ---- bonds ---- */

/* Rest lengths and frames at the present positions and orientations, every
   bond intact (broken = 0), as dem_bonds_init in 2D (after
   dem_check_unbonded3d's checks; nothing written on a failure). A bond of
   zero length is DEM_ERR_BAD_BOND. */
DEM_FN int dem_bonds_init3d(dem_system3d *s) {
    long where;
    int st, k;
    if ((st = dem__check_all3d(s, 0, &where)) != DEM_OK) return st;
    for (k = 0; k < s->b.n; ++k) {
        double xi[3], xj[3], e[3], d;
        int a = s->b.i[k], c = s->b.j[k];
        dem__x_of3d(&s->p, a, xi); dem__x_of3d(&s->p, c, xj);
        e[0] = xj[0] - xi[0]; e[1] = xj[1] - xi[1]; e[2] = xj[2] - xi[2];
        d = sqrt(dem__dot3(e, e));
        if (!(d > 0) || !dem__finite(d) || !((double)(dem_real)d > 0)) return DEM_ERR_BAD_BOND;
    }
    for (k = 0; k < s->b.n; ++k) {
        double xi[3], xj[3], n[3], m[3], qi[4], qj[4], ci[4], cj[4], c0[4], u[3], d;
        dem_real *fr = s->b.frame + (size_t)DEM_BOND_FRAME3D * (size_t)k;
        int a = s->b.i[k], c = s->b.j[k], h;
        dem__x_of3d(&s->p, a, xi); dem__x_of3d(&s->p, c, xj);
        n[0] = xj[0] - xi[0]; n[1] = xj[1] - xi[1]; n[2] = xj[2] - xi[2];
        d = sqrt(dem__dot3(n, n));
        for (h = 0; h < 3; ++h) { n[h] /= d; m[h] = -n[h]; }
        dem__q_of3d(&s->p, a, qi); dem__q_of3d(&s->p, c, qj);
        dem__qconj(qi, ci); dem__qconj(qj, cj);
        s->b.rest[k] = (dem_real)d;
        s->b.broken[k] = 0;
        dem__qrot(ci, n, u); /* the bond direction in i's body frame */
        for (h = 0; h < 3; ++h) fr[h] = (dem_real)u[h];
        dem__qrot(cj, m, u); /* the direction to i in j's body frame */
        for (h = 0; h < 3; ++h) fr[3 + h] = (dem_real)u[h];
        dem__qmul(cj, qi, c0);
        for (h = 0; h < 4; ++h) fr[6 + h] = (dem_real)c0[h];
    }
    return DEM_OK;
}

/* One bond's law (see BONDS IN 3D above): the force on j (on i: -fj), the
   torques on i and j, and the quantities of the strength criterion. */
typedef struct dem__bond3d {
    double n[3], d;
    double fj[3], ti[3], tj[3];
    double fn, fs, mt, mb, energy;
} dem__bond3d;

DEM_FN void dem__bond_eval3d(const dem_system3d *s, int k, dem__bond3d *o) {
    const dem_spheres3d *p = &s->p;
    const dem_params3d *q = &s->prm;
    const dem_real *fr = s->b.frame + (size_t)DEM_BOND_FRAME3D * (size_t)k;
    int a = s->b.i[k], c = s->b.j[k], h;
    double xi[3], xj[3], qi[4], qj[4], ci[4], c0[4], t4[4], pq[4], ui[3], uj[3], bi[3], bj[3];
    double w[3], sv[3], g[3], G[3], pv[3], tmp[3], wn, pn, pp, stretch, Gn, ri, rj, ft2, fnj;
    double kn = q->bond_kn, ks = q->bond_ks, kt = q->bond_kt, kb = q->bond_kb;
    ri = (double)p->radius[a]; rj = (double)p->radius[c];
    dem__x_of3d(p, a, xi); dem__x_of3d(p, c, xj);
    dem__q_of3d(p, a, qi); dem__q_of3d(p, c, qj);
    for (h = 0; h < 3; ++h) {
        o->n[h] = xj[h] - xi[h];
        ui[h] = (double)fr[h]; uj[h] = (double)fr[3 + h];
    }
    for (h = 0; h < 4; ++h) c0[h] = (double)fr[6 + h];
    o->d = sqrt(dem__dot3(o->n, o->n));
    dem__qrot(qi, ui, bi);
    dem__qrot(qj, uj, bj);
    if (o->d > 0) for (h = 0; h < 3; ++h) o->n[h] /= o->d;
    else for (h = 0; h < 3; ++h) o->n[h] = bi[h]; /* coincident centres: i's bond direction */
    /* shear: the perpendicular offset of the two material points that met at the bond */
    for (h = 0; h < 3; ++h) w[h] = rj * bj[h] - ri * bi[h];
    wn = dem__dot3(w, o->n);
    for (h = 0; h < 3; ++h) sv[h] = w[h] - wn * o->n[h];
    /* relative rotation p = q_j c0 conj(q_i): the identity at bonding */
    dem__qconj(qi, ci);
    dem__qmul(qj, c0, t4);
    dem__qmul(t4, ci, pq);
    pv[0] = pq[1]; pv[1] = pq[2]; pv[2] = pq[3];
    pn = dem__dot3(pv, o->n);
    pp = dem__dot3(pv, pv);
    stretch = o->d - (double)s->b.rest[k];
    /* dU/dp_v and dU/dn */
    for (h = 0; h < 3; ++h) {
        g[h] = 4 * kb * pv[h] + 4 * (kt - kb) * pn * o->n[h];
        G[h] = -ks * wn * w[h] + 4 * (kt - kb) * pn * pv[h];
    }
    Gn = dem__dot3(G, o->n);
    fnj = -kn * stretch;
    ft2 = 0;
    for (h = 0; h < 3; ++h) {
        double ft = -(G[h] - Gn * o->n[h]) / (o->d > 0 ? o->d : 1);
        o->fj[h] = fnj * o->n[h] + ft;
        ft2 += ft * ft;
    }
    /* torques: the shear spring's lever at each sphere, and the rotation springs */
    dem__cross3(sv, bj, tmp);
    for (h = 0; h < 3; ++h) o->tj[h] = rj * ks * tmp[h];
    dem__cross3(sv, bi, tmp);
    for (h = 0; h < 3; ++h) o->ti[h] = -ri * ks * tmp[h];
    dem__cross3(pv, g, tmp);
    for (h = 0; h < 3; ++h) {
        o->tj[h] -= 0.5 * (pq[0] * g[h] + tmp[h]);
        o->ti[h] += 0.5 * (pq[0] * g[h] - tmp[h]);
    }
    o->fn = kn * stretch;
    o->fs = sqrt(ft2);
    o->mt = 2 * kt * fabs(pn);
    o->mb = 2 * kb * sqrt(pp - pn * pn > 0 ? pp - pn * pn : 0);
    o->energy = 0.5 * kn * stretch * stretch + 0.5 * ks * dem__dot3(sv, sv) + 2 * kt * pn * pn +
                2 * kb * (pp - pn * pn);
}

/* The parallel bond's stresses on a section of radius R_b = lambda min(r_i, r_j):
   A = pi R_b^2, I = pi R_b^4 / 4, J = 2 I. */
DEM_FN void dem__bond_stress3d(const dem_system3d *s, int k, const dem__bond3d *o, double *sigma, double *tau) {
    double ri = (double)s->p.radius[s->b.i[k]], rj = (double)s->p.radius[s->b.j[k]];
    double R = s->prm.bond_lambda * (ri < rj ? ri : rj), A = DEM__PI * R * R, I = 0.25 * A * R * R;
    *sigma = o->fn / A + o->mb * R / I;
    *tau = o->fs / A + o->mt * R / (2 * I);
}

DEM_FN int dem__bond_breaks3d(const dem_system3d *s, int k, const dem__bond3d *o) {
    double f = s->b.strength ? (double)s->b.strength[k] : 1, sigma, tau;
    if (s->prm.bond_tensile_strength == HUGE_VAL && s->prm.bond_shear_strength == HUGE_VAL) return 0;
    dem__bond_stress3d(s, k, o, &sigma, &tau);
    return sigma >= f * s->prm.bond_tensile_strength || tau >= f * s->prm.bond_shear_strength;
}

/* Public read-back of bond k (intact or not: the springs as if intact). */
DEM_FN int dem_bond_state_of3d(const dem_system3d *s, int k, dem_bond_state3d *out) {
    dem__bond3d o;
    int a, c;
    if (dem__check_views3d(s) || !out || k < 0 || k >= s->b.n) return DEM_ERR_INVALID_ARGUMENT;
    a = s->b.i[k]; c = s->b.j[k];
    if (a < 0 || a >= s->p.n || c < 0 || c >= s->p.n || a == c) return DEM_ERR_BAD_BOND;
    dem__bond_eval3d(s, k, &o);
    out->nx = o.n[0]; out->ny = o.n[1]; out->nz = o.n[2]; out->d = o.d;
    out->fn = o.fn; out->fs = o.fs; out->mt = o.mt; out->mb = o.mb; out->energy = o.energy;
    dem__bond_stress3d(s, k, &o, &out->sigma, &out->tau);
    return DEM_OK;
}

/* ---- the critical step ---- */

DEM_FN double dem__stiffest3d(const dem_params3d *q) {
    double k = q->contact_kn;
    if (q->contact_kt > k) k = q->contact_kt;
    if (q->bond_kn > k) k = q->bond_kn;
    if (q->bond_ks > k) k = q->bond_ks;
    return k;
}
DEM_FN double dem__stiffest_rot3d(const dem_params3d *q) { return q->bond_kt > q->bond_kb ? q->bond_kt : q->bond_kb; }

DEM_FN int dem__critical_dt3d(const dem_system3d *s, double k, double kr, double *out) {
    const dem_spheres3d *p = &s->p;
    double dt = HUGE_VAL;
    int i;
    for (i = 0; i < p->n; ++i) {
        double r = (double)p->radius[i], m = (double)p->mass[i], in = (double)p->inertia[i], a, b;
        if (!(r > 0) || !(m > 0) || !(in > 0) || !dem__finite(r) || !dem__finite(m) || !dem__finite(in))
            return DEM_ERR_BAD_PARTICLE;
        if (!(k > 0) && !(kr > 0)) continue;
        a = k > 0 ? sqrt(m / k) : HUGE_VAL;
        b = sqrt(in / (k * r * r + kr));
        if (a < dt) dt = a;
        if (b < dt) dt = b;
    }
    if (!(dt > 0)) return DEM_ERR_NO_STABLE_STEP;
    *out = dt;
    return DEM_OK;
}

/* As dem_critical_dt: min over spheres of sqrt(m / k) and sqrt(I / (k r^2 + kr)),
   k = max(contact_kn, contact_kt, bond_kn, bond_ks), kr = max(bond_kt, bond_kb). */
DEM_FN int dem_critical_dt3d(const dem_system3d *s, double *dt) {
    int st = dem__check_views3d(s);
    if (st) return st;
    if (!dt) return DEM_ERR_INVALID_ARGUMENT;
    if ((st = dem__check_params3d(&s->prm)) != DEM_OK) return st;
    return dem__critical_dt3d(s, dem__stiffest3d(&s->prm), dem__stiffest_rot3d(&s->prm), dt);
}

/* ---- the Verlet list ---- */

/* The grid over the spheres' bounding box: cells no smaller than
   2 r_max + skin and at most dem__cells_max(n) of them. */
typedef struct dem__grid3d {
    double lo[3], w;
    int nc[3];
} dem__grid3d;

DEM_FN int dem__grid_of3d(const dem_system3d *s, size_t ncells_max, dem__grid3d *g) {
    const dem_spheres3d *p = &s->p;
    double hi[3], rmax = 0, ext[3];
    int i, c;
    for (c = 0; c < 3; ++c) { g->lo[c] = 0; hi[c] = 0; }
    for (i = 0; i < p->n; ++i) {
        double x[3];
        dem__x_of3d(p, i, x);
        for (c = 0; c < 3; ++c) {
            if (i == 0 || x[c] < g->lo[c]) g->lo[c] = x[c];
            if (i == 0 || x[c] > hi[c]) hi[c] = x[c];
        }
        if ((double)p->radius[i] > rmax) rmax = (double)p->radius[i];
    }
    for (c = 0; c < 3; ++c) {
        ext[c] = hi[c] - g->lo[c];
        if (!dem__finite(ext[c])) return DEM_ERR_BAD_STATE;
    }
    g->w = 2 * rmax + s->prm.skin;
    for (;;) {
        double cells = 1;
        for (c = 0; c < 3; ++c) {
            double m = floor(ext[c] / g->w) + 1;
            g->nc[c] = m < 2e9 ? (int)m : 2000000000;
            cells *= (double)g->nc[c];
        }
        if (cells <= (double)ncells_max) break;
        g->w *= 1.26;
    }
    return DEM_OK;
}

DEM_FN int dem__cell_ix3d(const dem__grid3d *g, double u, int c) {
    double k = floor((u - g->lo[c]) / g->w);
    return k < 0 ? 0 : k >= (double)g->nc[c] ? g->nc[c] - 1 : (int)k;
}

/* The bond joining a and c (-1: none), from the per-sphere bond lists. */
DEM_FN int dem__bond_between3d(const dem_system3d *s, const dem__work3d *wk, int a, int c) {
    int o;
    for (o = wk->bond_start[a]; o < wk->bond_start[a + 1]; ++o) {
        int k = wk->bond_adj[o];
        if ((s->b.i[k] == a && s->b.j[k] == c) || (s->b.i[k] == c && s->b.j[k] == a)) return k;
    }
    return -1;
}

/* The tangential spring of (a, c) in the old list (0 when not there). */
DEM_FN void dem__old_ut3d(const dem_system3d *s, const dem__work3d *wk, int a, int c, dem_real *ut) {
    int o;
    ut[0] = ut[1] = ut[2] = 0;
    for (o = wk->old_start[a]; o < wk->old_start[a + 1]; ++o)
        if (s->c.j[o] == c) {
            ut[0] = s->c.utx[o]; ut[1] = s->c.uty[o]; ut[2] = s->c.utz[o];
            return;
        }
}

DEM_FN int dem__add_entry3d(const dem_system3d *s, const dem__work3d *wk, int a, int c, int bond, int *m) {
    if (*m >= s->c.cap) return DEM_ERR_CAPACITY;
    wk->ni[*m] = a; wk->nj[*m] = c; wk->nbond[*m] = bond;
    dem__old_ut3d(s, wk, a, c, wk->nut + 3 * (size_t)*m);
    ++*m;
    return DEM_OK;
}

/* Builds the list into the scratch and copies it into s->c only when it
   fits (DEM_ERR_CAPACITY: nothing changed). */
DEM_FN int dem__rebuild3d(dem_system3d *s, const dem__work3d *wk) {
    const dem_spheres3d *p = &s->p;
    dem__grid3d g;
    int n = p->n, i, k, m = 0, st, total, c;
    for (k = 0; k < s->b.n; ++k)
        if (s->b.i[k] < 0 || s->b.i[k] >= n || s->b.j[k] < 0 || s->b.j[k] >= n) return DEM_ERR_BAD_BOND;
    if ((st = dem__grid_of3d(s, wk->ncells_max, &g)) != DEM_OK) return st;
    dem__bond_csr3d(s, wk);
    total = g.nc[0] * g.nc[1] * g.nc[2];
    /* the grid by a counting sort, each cell's spheres in index order */
    memset(wk->cell_start, 0, sizeof(int) * ((size_t)total + 1));
    for (i = 0; i < n; ++i) {
        int cell = (dem__cell_ix3d(&g, (double)p->z[i], 2) * g.nc[1] + dem__cell_ix3d(&g, (double)p->y[i], 1)) * g.nc[0] +
                   dem__cell_ix3d(&g, (double)p->x[i], 0);
        wk->cell_of[i] = cell;
        wk->cell_start[cell + 1]++;
    }
    for (c = 0; c < total; ++c) wk->cell_start[c + 1] += wk->cell_start[c];
    for (i = 0; i < n; ++i) wk->cell_list[wk->cell_start[wk->cell_of[i]]++] = i;
    for (c = total; c > 0; --c) wk->cell_start[c] = wk->cell_start[c - 1];
    wk->cell_start[0] = 0;
    /* the old list's entries per sphere (it is in increasing i: a list
       changed by hand is refused before anything is indexed) */
    for (k = 0; k < s->c.n; ++k)
        if (s->c.i[k] < 0 || s->c.i[k] >= n || (k > 0 && s->c.i[k] < s->c.i[k - 1])) return DEM_ERR_NOT_PREPARED;
    memset(wk->old_start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < s->c.n; ++k) wk->old_start[s->c.i[k] + 1]++;
    for (i = 0; i < n; ++i) wk->old_start[i + 1] += wk->old_start[i];
    for (i = 0; i < n; ++i) {
        double xi[3], ri = (double)p->radius[i];
        int ix[3], dx, dy, dz, w;
        dem__x_of3d(p, i, xi);
        for (c = 0; c < 3; ++c) ix[c] = dem__cell_ix3d(&g, xi[c], c);
        for (dz = -1; dz <= 1; ++dz)
            for (dy = -1; dy <= 1; ++dy)
                for (dx = -1; dx <= 1; ++dx) {
                    int cx = ix[0] + dx, cy = ix[1] + dy, cz = ix[2] + dz, cell, o;
                    if (cx < 0 || cy < 0 || cz < 0 || cx >= g.nc[0] || cy >= g.nc[1] || cz >= g.nc[2]) continue;
                    cell = (cz * g.nc[1] + cy) * g.nc[0] + cx;
                    for (o = wk->cell_start[cell]; o < wk->cell_start[cell + 1]; ++o) {
                        int j = wk->cell_list[o];
                        double e0, e1, e2, cut;
                        if (j <= i) continue;
                        e0 = (double)p->x[j] - xi[0]; e1 = (double)p->y[j] - xi[1]; e2 = (double)p->z[j] - xi[2];
                        cut = ri + (double)p->radius[j] + s->prm.skin;
                        if (e0 * e0 + e1 * e1 + e2 * e2 >= cut * cut) continue;
                        if ((st = dem__add_entry3d(s, wk, i, j, dem__bond_between3d(s, wk, i, j), &m)) != DEM_OK)
                            return st;
                    }
                }
        for (w = 0; w < s->w.n; ++w) {
            double gap = (xi[0] - (double)s->w.px[w]) * (double)s->w.nx[w] +
                         (xi[1] - (double)s->w.py[w]) * (double)s->w.ny[w] +
                         (xi[2] - (double)s->w.pz[w]) * (double)s->w.nz[w];
            if (gap < ri + s->prm.skin && (st = dem__add_entry3d(s, wk, i, -1 - w, -1, &m)) != DEM_OK) return st;
        }
    }
    memcpy(s->c.i, wk->ni, sizeof(int) * (size_t)m);
    memcpy(s->c.j, wk->nj, sizeof(int) * (size_t)m);
    memcpy(s->c.bond, wk->nbond, sizeof(int) * (size_t)m);
    for (k = 0; k < m; ++k) {
        s->c.utx[k] = wk->nut[3 * k]; s->c.uty[k] = wk->nut[3 * k + 1]; s->c.utz[k] = wk->nut[3 * k + 2];
    }
    s->c.n = m;
    for (i = 0; i < n; ++i) {
        wk->xref[3 * i] = p->x[i]; wk->xref[3 * i + 1] = p->y[i]; wk->xref[3 * i + 2] = p->z[i];
    }
    for (k = 0; k < s->w.n; ++k) {
        wk->wref[3 * k] = s->w.px[k]; wk->wref[3 * k + 1] = s->w.py[k]; wk->wref[3 * k + 2] = s->w.pz[k];
    }
    s->rebuilds++;
    return DEM_OK;
}

/* ---- forces ---- */

/* The 3D contact law: n from the first body to the second, overlap ov > 0,
   vr the second's contact point's velocity relative to the first's; ut the
   tangential spring (in and out). f: the force on the second body. */
DEM_FN void dem__contact_law3d(const double *n, double ov, const double *vr, double meff, double mu, double kn,
                               double kt, double zeta, double dt, double *ut, double *f) {
    double vn = dem__dot3(vr, n), fn = zeta > 0 ? kn * ov - 2 * zeta * sqrt(meff * kn) * vn : kn * ov;
    int h;
    if (fn < 0) fn = 0;
    for (h = 0; h < 3; ++h) f[h] = fn * n[h];
    if (mu > 0 && kt > 0) {
        double un = dem__dot3(ut, n), old2 = dem__dot3(ut, ut), new2, ft[3], f2, lim = mu * fn;
        /* the spring turned with the contact plane, its length kept */
        for (h = 0; h < 3; ++h) ut[h] -= un * n[h];
        new2 = dem__dot3(ut, ut);
        if (un != 0 && new2 > 0) {
            double sc = sqrt(old2 / new2);
            for (h = 0; h < 3; ++h) ut[h] *= sc;
        }
        for (h = 0; h < 3; ++h) {
            ut[h] += (vr[h] - vn * n[h]) * dt;
            ft[h] = -kt * ut[h];
        }
        f2 = dem__dot3(ft, ft);
        if (f2 > lim * lim) { /* slip: the spring cut back to the Coulomb limit */
            double sc = lim / sqrt(f2);
            for (h = 0; h < 3; ++h) { ft[h] *= sc; ut[h] = -ft[h] / kt; }
        }
        for (h = 0; h < 3; ++h) f[h] += ft[h];
    } else {
        ut[0] = ut[1] = ut[2] = 0;
    }
}

/* A contact's geometry: overlap, normal (first body to second), the second
   body's contact point's velocity relative to the first's, effective mass,
   friction, the radii whose lever arms carry the tangential force. */
typedef struct dem__touch3d {
    double ov, n[3], vr[3], meff, mu, ri, rj;
} dem__touch3d;

DEM_FN int dem__pair_touch3d(const dem_system3d *s, int a, int c, dem__touch3d *t) {
    const dem_spheres3d *p = &s->p;
    double xa[3], xc[3], va[3], vc[3], wa[3], wc[3], sa[3], sc[3], d;
    int h;
    t->ri = (double)p->radius[a]; t->rj = (double)p->radius[c];
    dem__x_of3d(p, a, xa); dem__x_of3d(p, c, xc);
    for (h = 0; h < 3; ++h) t->n[h] = xc[h] - xa[h];
    d = sqrt(dem__dot3(t->n, t->n));
    t->ov = t->ri + t->rj - d;
    if (!(t->ov > 0)) return 0;
    if (d > 0) for (h = 0; h < 3; ++h) t->n[h] /= d;
    else { t->n[0] = 1; t->n[1] = 0; t->n[2] = 0; }
    dem__v_of3d(p, a, va); dem__v_of3d(p, c, vc); dem__w_of3d(p, a, wa); dem__w_of3d(p, c, wc);
    dem__cross3(wa, t->n, sa);
    dem__cross3(wc, t->n, sc);
    /* the contact point halfway through the overlap, r - ov/2 from each centre: one
       point for both bodies, so a frictional pair keeps its angular momentum */
    for (h = 0; h < 3; ++h)
        t->vr[h] = (vc[h] - (t->rj - 0.5 * t->ov) * sc[h]) - (va[h] + (t->ri - 0.5 * t->ov) * sa[h]);
    t->meff = (double)p->mass[a] * (double)p->mass[c] / ((double)p->mass[a] + (double)p->mass[c]);
    t->mu = s->prm.friction;
    return 1;
}

/* Wall w (the first body) and sphere a (the second). */
DEM_FN int dem__wall_touch3d(const dem_system3d *s, int a, int w, dem__touch3d *t) {
    const dem_spheres3d *p = &s->p;
    const dem_walls3d *wl = &s->w;
    double x[3], v[3], om[3], sa[3], gap;
    t->ri = 0; t->rj = (double)p->radius[a];
    t->n[0] = (double)wl->nx[w]; t->n[1] = (double)wl->ny[w]; t->n[2] = (double)wl->nz[w];
    dem__x_of3d(p, a, x);
    gap = (x[0] - (double)wl->px[w]) * t->n[0] + (x[1] - (double)wl->py[w]) * t->n[1] +
          (x[2] - (double)wl->pz[w]) * t->n[2];
    t->ov = t->rj - gap;
    if (!(t->ov > 0)) return 0;
    dem__v_of3d(p, a, v); dem__w_of3d(p, a, om);
    dem__cross3(om, t->n, sa);
    t->vr[0] = v[0] - t->rj * sa[0] - (double)wl->vx[w];
    t->vr[1] = v[1] - t->rj * sa[1] - (double)wl->vy[w];
    t->vr[2] = v[2] - t->rj * sa[2] - (double)wl->vz[w];
    t->meff = (double)p->mass[a];
    t->mu = s->prm.wall_friction;
    return 1;
}

DEM_FN void dem__add3d(dem_real *x, dem_real *y, dem_real *z, int i, const double *f, double sign) {
    x[i] += (dem_real)(sign * f[0]); y[i] += (dem_real)(sign * f[1]); z[i] += (dem_real)(sign * f[2]);
}

/* Gravity and the external force of sphere i; the torque starts from the external one. */
DEM_FN void dem__body_force3d(dem_spheres3d *p, const dem_params3d *q, int i) {
    double m = (double)p->mass[i];
    p->fx[i] = (dem_real)(m * q->gravity_x + (p->fx_ext ? (double)p->fx_ext[i] : 0.0));
    p->fy[i] = (dem_real)(m * q->gravity_y + (p->fy_ext ? (double)p->fy_ext[i] : 0.0));
    p->fz[i] = (dem_real)(m * q->gravity_z + (p->fz_ext ? (double)p->fz_ext[i] : 0.0));
    p->tx[i] = p->tx_ext ? p->tx_ext[i] : 0;
    p->ty[i] = p->ty_ext ? p->ty_ext[i] : 0;
    p->tz[i] = p->tz_ext ? p->tz_ext[i] : 0;
}

/* ---- the bonds of a step, a block at a time ----

   As in 2D (see THE BONDS OF A STEP above dem__bond_lanes): a gather copies
   each bond's inputs into lanes (arrays of double; the length's square root
   taken there, two lanes at a time), loops without branches or calls
   evaluate dem__bond_eval3d's expressions, operation for operation, on every
   lane (the compiler vectorises them), the two further roots of the
   strength test are taken two lanes at a time, and the bonds are then
   applied one by one in their order, so that every sphere sums its forces
   and torques in the order of the bond-by-bond loop and the results are
   that loop's to the bit. A lane with coincident centres (d not positive,
   or not a number) is evaluated on its own by dem__bond_eval3d. */

#define DEM__BLK3D 32

typedef struct dem__bond_lanes3d {
    /* in: the ends and what the lane holds, x_j - x_i, its length, the
       radii, both orientations, the frame, rest length, strength factor */
    int a[DEM__BLK3D], c[DEM__BLK3D], what[DEM__BLK3D];
    double e[3][DEM__BLK3D], d[DEM__BLK3D], ri[DEM__BLK3D], rj[DEM__BLK3D];
    double qi[4][DEM__BLK3D], qj[4][DEM__BLK3D], ui[3][DEM__BLK3D], uj[3][DEM__BLK3D], c0[4][DEM__BLK3D];
    double rest[DEM__BLK3D], factor[DEM__BLK3D];
    /* out: the force on j, the torques, the strength test's quantities
       (ft2 and bb: the squares under its roots), 1 for a lane to look at
       twice (evaluated on its own, or the bond breaks) */
    double fj[3][DEM__BLK3D], ti[3][DEM__BLK3D], tj[3][DEM__BLK3D];
    double fn[DEM__BLK3D], ft2[DEM__BLK3D], bb[DEM__BLK3D], mt[DEM__BLK3D], fs[DEM__BLK3D], mb[DEM__BLK3D];
    double slow[DEM__BLK3D], special[DEM__BLK3D];
} dem__bond_lanes3d;

/* Bonds k0 .. k0 + nk - 1 into the lanes (nk <= DEM__BLK3D; the rest idle,
   as a unit bond along x at rest), with their lengths. */
DEM_FN void dem__bond_gather3d(const dem_system3d *s, int k0, int nk, dem__bond_lanes3d *L) {
    const dem_real *x = s->p.x, *y = s->p.y, *z = s->p.z, *rad = s->p.radius;
    const dem_real *qw = s->p.qw, *qx = s->p.qx, *qy = s->p.qy, *qz = s->p.qz, *fr0 = s->b.frame;
    const dem_real *rest = s->b.rest, *strength = s->b.strength;
    const int *bi = s->b.i, *bj = s->b.j;
    const unsigned char *broken = s->b.broken;
    unsigned n = (unsigned)s->p.n;
    double d2_even = 1;
    int l, h;
    for (l = 0; l < DEM__BLK3D; ++l) {
        int k = k0 + l, a = 0, c = 0, what = l >= nk || broken[k] ? DEM__LANE_IDLE : DEM__LANE_BOND;
        double d2 = 1;
        if (what == DEM__LANE_BOND) {
            a = bi[k]; c = bj[k];
            if (((unsigned)a >= n) | ((unsigned)c >= n) | (a == c)) what = DEM__LANE_BAD;
        }
        L->what[l] = what; L->a[l] = a; L->c[l] = c;
        if (what != DEM__LANE_BOND) {
            L->e[0][l] = 1; L->e[1][l] = 0; L->e[2][l] = 0; L->ri[l] = 1; L->rj[l] = 1;
            L->qi[0][l] = 1; L->qj[0][l] = 1; L->c0[0][l] = 1;
            for (h = 1; h < 4; ++h) { L->qi[h][l] = 0; L->qj[h][l] = 0; L->c0[h][l] = 0; }
            L->ui[0][l] = 1; L->uj[0][l] = -1;
            for (h = 1; h < 3; ++h) { L->ui[h][l] = 0; L->uj[h][l] = 0; }
            L->rest[l] = 1; L->factor[l] = 1;
        } else {
            const dem_real *fr = fr0 + (size_t)DEM_BOND_FRAME3D * (size_t)k;
            double e0 = (double)x[c] - (double)x[a], e1 = (double)y[c] - (double)y[a], e2 = (double)z[c] - (double)z[a];
            d2 = e0 * e0 + e1 * e1 + e2 * e2;
            L->e[0][l] = e0; L->e[1][l] = e1; L->e[2][l] = e2;
            L->ri[l] = (double)rad[a]; L->rj[l] = (double)rad[c];
            L->qi[0][l] = (double)qw[a]; L->qi[1][l] = (double)qx[a]; L->qi[2][l] = (double)qy[a]; L->qi[3][l] = (double)qz[a];
            L->qj[0][l] = (double)qw[c]; L->qj[1][l] = (double)qx[c]; L->qj[2][l] = (double)qy[c]; L->qj[3][l] = (double)qz[c];
            for (h = 0; h < 3; ++h) { L->ui[h][l] = (double)fr[h]; L->uj[h][l] = (double)fr[3 + h]; }
            for (h = 0; h < 4; ++h) L->c0[h][l] = (double)fr[6 + h];
            L->rest[l] = (double)rest[k];
            L->factor[l] = strength ? (double)strength[k] : 1.0;
        }
        if (l % 2 == 0) d2_even = d2;
        else dem__sqrt2(d2_even, d2, L->d + l - 1);
    }
}

/* dem__qrot's expressions on lanes: out = v + 2 (q0 (u x v) + u x (u x v)) */
#define DEM__QROT_LANE(q0, u0, u1, u2, v0, v1, v2, o0, o1, o2) do { \
        double t0_ = u1 * v2 - u2 * v1, t1_ = u2 * v0 - u0 * v2, t2_ = u0 * v1 - u1 * v0; \
        double s0_ = u1 * t2_ - u2 * t1_, s1_ = u2 * t0_ - u0 * t2_, s2_ = u0 * t1_ - u1 * t0_; \
        o0 = v0 + 2 * (q0 * t0_ + s0_); o1 = v1 + 2 * (q0 * t1_ + s1_); o2 = v2 + 2 * (q0 * t2_ + s2_); \
    } while (0)

/* dem__bond_eval3d's law on every lane (no branch, no call); slow where d
   is not positive. */
DEM_FN void dem__bond_lanes_law3d(const dem_params3d *q, dem__bond_lanes3d *DEM__RESTRICT L) {
    const double kn = q->bond_kn, ks = q->bond_ks, kt = q->bond_kt, kb = q->bond_kb;
    int l;
    for (l = 0; l < DEM__BLK3D; ++l) {
        double d = L->d[l], ri = L->ri[l], rj = L->rj[l], dd = d > 0 ? d : 1;
        double qi0 = L->qi[0][l], qi1 = L->qi[1][l], qi2 = L->qi[2][l], qi3 = L->qi[3][l];
        double qj0 = L->qj[0][l], qj1 = L->qj[1][l], qj2 = L->qj[2][l], qj3 = L->qj[3][l];
        double c00 = L->c0[0][l], c01 = L->c0[1][l], c02 = L->c0[2][l], c03 = L->c0[3][l];
        double bi0, bi1, bi2, bj0, bj1, bj2, n0, n1, n2, w0, w1, w2, wn, sv0, sv1, sv2;
        double ci1, ci2, ci3, t0, t1, t2, t3, p0, p1, p2, p3, pn, pp, stretch, g0, g1, g2, G0, G1, G2, Gn, fnj;
        double ft0, ft1, ft2, f2, x0, x1, x2, ti0, ti1, ti2, tj0, tj1, tj2, bb;
        DEM__QROT_LANE(qi0, qi1, qi2, qi3, L->ui[0][l], L->ui[1][l], L->ui[2][l], bi0, bi1, bi2);
        DEM__QROT_LANE(qj0, qj1, qj2, qj3, L->uj[0][l], L->uj[1][l], L->uj[2][l], bj0, bj1, bj2);
        n0 = L->e[0][l] / dd; n1 = L->e[1][l] / dd; n2 = L->e[2][l] / dd;
        w0 = rj * bj0 - ri * bi0; w1 = rj * bj1 - ri * bi1; w2 = rj * bj2 - ri * bi2;
        wn = w0 * n0 + w1 * n1 + w2 * n2;
        sv0 = w0 - wn * n0; sv1 = w1 - wn * n1; sv2 = w2 - wn * n2;
        /* pq = (q_j c0) conj(q_i), dem__qmul's expressions */
        ci1 = -qi1; ci2 = -qi2; ci3 = -qi3;
        t0 = qj0 * c00 - qj1 * c01 - qj2 * c02 - qj3 * c03;
        t1 = qj0 * c01 + qj1 * c00 + qj2 * c03 - qj3 * c02;
        t2 = qj0 * c02 - qj1 * c03 + qj2 * c00 + qj3 * c01;
        t3 = qj0 * c03 + qj1 * c02 - qj2 * c01 + qj3 * c00;
        p0 = t0 * qi0 - t1 * ci1 - t2 * ci2 - t3 * ci3;
        p1 = t0 * ci1 + t1 * qi0 + t2 * ci3 - t3 * ci2;
        p2 = t0 * ci2 - t1 * ci3 + t2 * qi0 + t3 * ci1;
        p3 = t0 * ci3 + t1 * ci2 - t2 * ci1 + t3 * qi0;
        pn = p1 * n0 + p2 * n1 + p3 * n2;
        pp = p1 * p1 + p2 * p2 + p3 * p3;
        stretch = d - L->rest[l];
        g0 = 4 * kb * p1 + 4 * (kt - kb) * pn * n0;
        g1 = 4 * kb * p2 + 4 * (kt - kb) * pn * n1;
        g2 = 4 * kb * p3 + 4 * (kt - kb) * pn * n2;
        G0 = -ks * wn * w0 + 4 * (kt - kb) * pn * p1;
        G1 = -ks * wn * w1 + 4 * (kt - kb) * pn * p2;
        G2 = -ks * wn * w2 + 4 * (kt - kb) * pn * p3;
        Gn = G0 * n0 + G1 * n1 + G2 * n2;
        fnj = -kn * stretch;
        ft0 = -(G0 - Gn * n0) / dd; ft1 = -(G1 - Gn * n1) / dd; ft2 = -(G2 - Gn * n2) / dd;
        L->fj[0][l] = fnj * n0 + ft0; L->fj[1][l] = fnj * n1 + ft1; L->fj[2][l] = fnj * n2 + ft2;
        f2 = 0;
        f2 += ft0 * ft0; f2 += ft1 * ft1; f2 += ft2 * ft2;
        /* torques: the shear spring's lever at each sphere, and the rotation springs */
        x0 = sv1 * bj2 - sv2 * bj1; x1 = sv2 * bj0 - sv0 * bj2; x2 = sv0 * bj1 - sv1 * bj0;
        tj0 = rj * ks * x0; tj1 = rj * ks * x1; tj2 = rj * ks * x2;
        x0 = sv1 * bi2 - sv2 * bi1; x1 = sv2 * bi0 - sv0 * bi2; x2 = sv0 * bi1 - sv1 * bi0;
        ti0 = -ri * ks * x0; ti1 = -ri * ks * x1; ti2 = -ri * ks * x2;
        x0 = p2 * g2 - p3 * g1; x1 = p3 * g0 - p1 * g2; x2 = p1 * g1 - p2 * g0;
        tj0 -= 0.5 * (p0 * g0 + x0); tj1 -= 0.5 * (p0 * g1 + x1); tj2 -= 0.5 * (p0 * g2 + x2);
        ti0 += 0.5 * (p0 * g0 - x0); ti1 += 0.5 * (p0 * g1 - x1); ti2 += 0.5 * (p0 * g2 - x2);
        L->ti[0][l] = ti0; L->ti[1][l] = ti1; L->ti[2][l] = ti2;
        L->tj[0][l] = tj0; L->tj[1][l] = tj1; L->tj[2][l] = tj2;
        bb = pp - pn * pn;
        L->fn[l] = kn * stretch;
        L->ft2[l] = f2;
        L->mt[l] = 2 * kt * fabs(pn);
        L->bb[l] = bb > 0 ? bb : 0;
        L->slow[l] = d > 0 ? 0.0 : 1.0;
    }
}

/* dem__bond_breaks3d on every lane (strengths not both infinite), its two
   roots taken two lanes at a time first; special: slow, idle or bad, or breaking. */
DEM_FN void dem__bond_lanes_test3d(const dem_params3d *q, int breaks, dem__bond_lanes3d *DEM__RESTRICT L) {
    const double lambda = q->bond_lambda, ts = q->bond_tensile_strength, ss = q->bond_shear_strength;
    const double kb = q->bond_kb;
    int l;
    if (!breaks) {
        for (l = 0; l < DEM__BLK3D; ++l) L->special[l] = ((L->slow[l] != 0) | (L->what[l] != DEM__LANE_BOND)) ? 1.0 : 0.0;
        return;
    }
    for (l = 0; l < DEM__BLK3D; l += 2) {
        dem__sqrt2(L->ft2[l], L->ft2[l + 1], L->fs + l);
        dem__sqrt2(L->bb[l], L->bb[l + 1], L->mb + l);
    }
    for (l = 0; l < DEM__BLK3D; ++l) {
        double ri = L->ri[l], rj = L->rj[l], R = lambda * (ri < rj ? ri : rj), A = DEM__PI * R * R, I = 0.25 * A * R * R;
        double mb = 2 * kb * L->mb[l], f = L->factor[l];
        double sigma = L->fn[l] / A + mb * R / I, tau = L->fs[l] / A + L->mt[l] * R / (2 * I);
        L->special[l] = ((L->slow[l] != 0) | (L->what[l] != DEM__LANE_BOND) | (sigma >= f * ts) | (tau >= f * ss)) ? 1.0 : 0.0;
    }
}

/* What the bond pass reports, and the sphere whose force and torque it
   holds in registers (bonds are listed mostly by their first sphere). */
typedef struct dem__bond_tally3d {
    int st, held;
    dem_real h[6];
} dem__bond_tally3d;

/* Bond k breaks: marked, listed, counted. */
DEM_FN void dem__bond_break3d(dem_system3d *s, int k, int *st) {
    s->b.broken[k] = 1;
    if (s->broken_list && s->n_broken < s->broken_cap) s->broken_list[s->n_broken] = k;
    else if (*st == DEM_OK) *st = DEM_ERR_CAPACITY;
    s->n_broken++;
    s->n_broken_total++;
}

/* Holds sphere a (writing back the one held before; -1: none). */
DEM_FN void dem__bond_hold3d(dem_spheres3d *p, int a, dem__bond_tally3d *t) {
    if (t->held == a) return;
    if (t->held >= 0) {
        int b = t->held;
        p->fx[b] = t->h[0]; p->fy[b] = t->h[1]; p->fz[b] = t->h[2];
        p->tx[b] = t->h[3]; p->ty[b] = t->h[4]; p->tz[b] = t->h[5];
    }
    t->held = a;
    if (a >= 0) {
        t->h[0] = p->fx[a]; t->h[1] = p->fy[a]; t->h[2] = p->fz[a];
        t->h[3] = p->tx[a]; t->h[4] = p->ty[a]; t->h[5] = p->tz[a];
    }
}

/* The block's bonds in their order, as dem__bond_forces3d's loop applies
   them (the force on j, on i, the torque on i, on j), a slow lane
   evaluated on its own. */
DEM_FN void dem__bond_block_apply3d(dem_system3d *s, int k0, int nk, const dem__bond_lanes3d *L, int breaks,
                                    dem__bond_tally3d *t) {
    dem_spheres3d *p = &s->p;
    dem_real *fx = p->fx, *fy = p->fy, *fz = p->fz, *tx = p->tx, *ty = p->ty, *tz = p->tz;
    dem_real h0 = t->h[0], h1 = t->h[1], h2 = t->h[2], h3 = t->h[3], h4 = t->h[4], h5 = t->h[5];
    int held = t->held, l;
    for (l = 0; l < nk; ++l) {
        int k = k0 + l, a = L->a[l], c = L->c[l];
        double f0 = L->fj[0][l], f1 = L->fj[1][l], f2 = L->fj[2][l];
        double ti0 = L->ti[0][l], ti1 = L->ti[1][l], ti2 = L->ti[2][l];
        double tj0 = L->tj[0][l], tj1 = L->tj[1][l], tj2 = L->tj[2][l];
        if (L->special[l] != 0) {
            if (L->what[l] != DEM__LANE_BOND) {
                if (L->what[l] == DEM__LANE_BAD) t->st = DEM_ERR_BAD_BOND;
                continue;
            }
            if (L->slow[l] != 0) {
                dem__bond3d o;
                dem__bond_eval3d(s, k, &o);
                if (breaks && dem__bond_breaks3d(s, k, &o)) { dem__bond_break3d(s, k, &t->st); continue; }
                f0 = o.fj[0]; f1 = o.fj[1]; f2 = o.fj[2];
                ti0 = o.ti[0]; ti1 = o.ti[1]; ti2 = o.ti[2];
                tj0 = o.tj[0]; tj1 = o.tj[1]; tj2 = o.tj[2];
            } else {
                dem__bond_break3d(s, k, &t->st);
                continue;
            }
        }
        if (a != held) {
            if (held >= 0) { fx[held] = h0; fy[held] = h1; fz[held] = h2; tx[held] = h3; ty[held] = h4; tz[held] = h5; }
            held = a; h0 = fx[a]; h1 = fy[a]; h2 = fz[a]; h3 = tx[a]; h4 = ty[a]; h5 = tz[a];
        }
        fx[c] += (dem_real)f0; fy[c] += (dem_real)f1; fz[c] += (dem_real)f2;
        h0 += (dem_real)(-f0); h1 += (dem_real)(-f1); h2 += (dem_real)(-f2);
        h3 += (dem_real)ti0; h4 += (dem_real)ti1; h5 += (dem_real)ti2;
        tx[c] += (dem_real)tj0; ty[c] += (dem_real)tj1; tz[c] += (dem_real)tj2;
    }
    t->held = held;
    t->h[0] = h0; t->h[1] = h1; t->h[2] = h2; t->h[3] = h3; t->h[4] = h4; t->h[5] = h5;
}

/* The bonds, in bond order: a bond whose stresses reach a strength breaks
   before its force is applied. DEM_ERR_CAPACITY: more breaks than broken_list
   holds; DEM_ERR_BAD_BOND: an end that is not a sphere (that bond skipped). */
DEM_FN int dem__bond_forces3d(dem_system3d *s) {
    dem__bond_lanes3d L;
    dem__bond_tally3d t;
    int k, breaks = !(s->prm.bond_tensile_strength == HUGE_VAL && s->prm.bond_shear_strength == HUGE_VAL);
    memset(&t, 0, sizeof t);
    t.st = DEM_OK; t.held = -1;
    for (k = 0; k < s->b.n; k += DEM__BLK3D) {
        int nk = s->b.n - k < DEM__BLK3D ? s->b.n - k : DEM__BLK3D;
        dem__bond_gather3d(s, k, nk, &L);
        dem__bond_lanes_law3d(&s->prm, &L);
        dem__bond_lanes_test3d(&s->prm, breaks, &L);
        dem__bond_block_apply3d(s, k, nk, &L, breaks, &t);
    }
    dem__bond_hold3d(&s->p, -1, &t);
    /* no list at all: breaks are counted, not a capacity fault */
    if (t.st == DEM_ERR_CAPACITY && !s->broken_list) t.st = DEM_OK;
    return t.st;
}

/* The contacts of the list. DEM_ERR_BLOW_UP: an overlap beyond the smaller
   radius; DEM_ERR_NOT_PREPARED: an entry naming no sphere or wall. */
DEM_FN int dem__contact_forces3d(dem_system3d *s, double dt) {
    dem_spheres3d *p = &s->p;
    const dem_params3d *q = &s->prm;
    double zeta = dem__zeta(q->restitution);
    int k, st = DEM_OK, touching = 0;
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], bond = s->c.bond[k], h, hit;
        dem__touch3d t;
        double ut[3], f[3], tq[3];
        if (a < 0 || a >= p->n || c >= p->n || c < -s->w.n || c == a || bond >= s->b.n) { st = DEM_ERR_NOT_PREPARED; continue; }
        if (c >= 0 && bond >= 0 && !s->b.broken[bond]) { s->c.utx[k] = s->c.uty[k] = s->c.utz[k] = 0; continue; }
        hit = c >= 0 ? dem__pair_touch3d(s, a, c, &t) : dem__wall_touch3d(s, a, -1 - c, &t);
        if (!hit) { s->c.utx[k] = s->c.uty[k] = s->c.utz[k] = 0; continue; }
        ++touching;
        if (t.ov > (c >= 0 ? (t.ri < t.rj ? t.ri : t.rj) : t.rj) && st == DEM_OK) st = DEM_ERR_BLOW_UP;
        ut[0] = (double)s->c.utx[k]; ut[1] = (double)s->c.uty[k]; ut[2] = (double)s->c.utz[k];
        dem__contact_law3d(t.n, t.ov, t.vr, t.meff, t.mu, q->contact_kn, q->contact_kt, zeta, dt, ut, f);
        s->c.utx[k] = (dem_real)ut[0]; s->c.uty[k] = (dem_real)ut[1]; s->c.utz[k] = (dem_real)ut[2];
        /* the tangential part's torques, about the contact point (pairs) or the surface (walls) */
        dem__cross3(t.n, f, tq);
        if (c >= 0) {
            dem__add3d(p->fx, p->fy, p->fz, c, f, 1);
            dem__add3d(p->fx, p->fy, p->fz, a, f, -1);
            dem__add3d(p->tx, p->ty, p->tz, a, tq, -(t.ri - 0.5 * t.ov));
            dem__add3d(p->tx, p->ty, p->tz, c, tq, -(t.rj - 0.5 * t.ov));
        } else {
            int w = -1 - c;
            dem__add3d(p->fx, p->fy, p->fz, a, f, 1);
            dem__add3d(p->tx, p->ty, p->tz, a, tq, -t.rj);
            for (h = 0; h < 3; ++h) f[h] = -f[h];
            dem__add3d(s->w.fx, s->w.fy, s->w.fz, w, f, 1);
        }
    }
    s->n_touching = touching;
    return st;
}

DEM_FN int dem__damping3d(const dem_params3d *q) { return q->local_damping > 0 || q->viscous_damping > 0; }

DEM_FN void dem__damp_one3d(dem_spheres3d *p, int i, double al, double ga) {
    double m = (double)p->mass[i], in = (double)p->inertia[i];
    p->fx[i] = (dem_real)dem__damped((double)p->fx[i], (double)p->vx[i], al, ga, m);
    p->fy[i] = (dem_real)dem__damped((double)p->fy[i], (double)p->vy[i], al, ga, m);
    p->fz[i] = (dem_real)dem__damped((double)p->fz[i], (double)p->vz[i], al, ga, m);
    p->tx[i] = (dem_real)dem__damped((double)p->tx[i], (double)p->wx[i], al, ga, in);
    p->ty[i] = (dem_real)dem__damped((double)p->ty[i], (double)p->wy[i], al, ga, in);
    p->tz[i] = (dem_real)dem__damped((double)p->tz[i], (double)p->wz[i], al, ga, in);
}

/* Every force at the present positions, the body forces set first. */
DEM_FN int dem__forces3d(dem_system3d *s, double dt) {
    int i, k, st_b, st_c;
    for (i = 0; i < s->p.n; ++i) dem__body_force3d(&s->p, &s->prm, i);
    for (k = 0; k < s->w.n; ++k) { s->w.fx[k] = 0; s->w.fy[k] = 0; s->w.fz[k] = 0; }
    s->n_broken = 0;
    st_b = dem__bond_forces3d(s);
    st_c = dem__contact_forces3d(s, dt);
    if (dem__damping3d(&s->prm))
        for (i = 0; i < s->p.n; ++i)
            if (dem__flag3d(&s->p, i) == DEM_FREE) dem__damp_one3d(&s->p, i, s->prm.local_damping, s->prm.viscous_damping);
    return st_c ? st_c : st_b;
}

DEM_FN int dem__forces_finite3d(const dem_system3d *s) {
    const dem_spheres3d *p = &s->p;
    dem_real z = 0;
    int i, k;
    for (i = 0; i < p->n; ++i)
        z += dem__nan_unless_finite(p->fx[i]) + dem__nan_unless_finite(p->fy[i]) + dem__nan_unless_finite(p->fz[i]) +
             dem__nan_unless_finite(p->tx[i]) + dem__nan_unless_finite(p->ty[i]) + dem__nan_unless_finite(p->tz[i]);
    for (k = 0; k < s->w.n; ++k)
        z += dem__nan_unless_finite(s->w.fx[k]) + dem__nan_unless_finite(s->w.fy[k]) + dem__nan_unless_finite(s->w.fz[k]);
    return z == 0;
}

/* ---- set-up and step ---- */

/* As dem_prepare: validates (dem_check3d), builds the Verlet list and
   evaluates the first forces (bonds may break here). Call again after
   changing a count, a position or orientation by hand, a radius, mass or
   inertia, a bond or a wall. On one of dem_check3d's statuses nothing was
   written; DEM_ERR_NON_FINITE when a first force is not finite. */
DEM_FN int dem_prepare3d(dem_system3d *s) {
    dem__work3d wk;
    long rebuilds, broken_total;
    int st, k, prev = 0, old_n;
    if (s) s->prep.done = 0;
    if ((st = dem__check_all3d(s, 1, NULL)) != DEM_OK) return st;
    dem__work_of3d(s, &wk);
    /* keep the contact history only if the old list is one dem.h could have written */
    old_n = s->c.n;
    if (s->c.n < 0 || s->c.n > s->c.cap) s->c.n = 0;
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k];
        if (a < prev || a >= s->p.n || c >= s->p.n || (c >= 0 && c <= a) || c < -s->w.n) break;
        prev = a;
    }
    if (k < s->c.n) s->c.n = 0;
    rebuilds = s->rebuilds; broken_total = s->n_broken_total;
    s->rebuilds = 0;
    s->n_broken_total = 0;
    if ((st = dem__rebuild3d(s, &wk)) != DEM_OK) {
        s->c.n = old_n; s->rebuilds = rebuilds; s->n_broken_total = broken_total;
        return st;
    }
    s->prep.n = s->p.n; s->prep.nb = s->b.n; s->prep.nw = s->w.n; s->prep.cap = s->c.cap;
    s->prep.k = dem__stiffest3d(&s->prm); s->prep.kr = dem__stiffest_rot3d(&s->prm);
    if (dem__critical_dt3d(s, s->prep.k, s->prep.kr, &s->prep.dt_crit) != DEM_OK) s->prep.dt_crit = 0;
    s->prep.done = 1;
    st = dem__forces3d(s, 0);
    if (!dem__forces_finite3d(s)) { s->prep.done = 0; return DEM_ERR_NON_FINITE; }
    return st == DEM_ERR_CAPACITY ? DEM_OK : st;
}

DEM_FN int dem__step_ready3d(dem_system3d *s, double dt, dem__work3d *wk) {
    double k, kr;
    int st;
    if ((st = dem__check_views3d(s)) != DEM_OK) return st;
    if ((st = dem__check_params3d(&s->prm)) != DEM_OK) return st;
    if (!(dt > 0) || !dem__finite(dt)) return DEM_ERR_BAD_STEP;
    if ((st = dem__work_of3d(s, wk)) != DEM_OK) return st;
    if (!s->prep.done || s->prep.n != s->p.n || s->prep.nb != s->b.n || s->prep.nw != s->w.n ||
        s->prep.cap != s->c.cap || s->c.n < 0 || s->c.n > s->c.cap)
        return DEM_ERR_NOT_PREPARED;
    if (s->prm.allow_large_dt) return DEM_OK;
    k = dem__stiffest3d(&s->prm); kr = dem__stiffest_rot3d(&s->prm);
    if (k != s->prep.k || kr != s->prep.kr) {
        if ((st = dem__critical_dt3d(s, k, kr, &s->prep.dt_crit)) != DEM_OK) return st;
        s->prep.k = k; s->prep.kr = kr;
    }
    if (!(s->prep.dt_crit > 0)) return DEM_ERR_NO_STABLE_STEP;
    return dt > s->prep.dt_crit ? DEM_ERR_UNSTABLE : DEM_OK;
}

/* A force-driven wall's velocity change over h (0: a velocity-driven wall). */
DEM_FN int dem__wall_dv3d(const dem_walls3d *w, int k, double h, double *dv) {
    if (dem__wmode3d(w, k) != DEM_WALL_FORCE) return 0;
    dv[0] = h * (double)(w->fext_x[k] + w->fx[k]) / (double)w->mass[k];
    dv[1] = h * (double)(w->fext_y[k] + w->fy[k]) / (double)w->mass[k];
    dv[2] = h * (double)(w->fext_z[k] + w->fz[k]) / (double)w->mass[k];
    return 1;
}

/* Where the step would take every sphere and wall, nothing written:
   DEM_ERR_NON_FINITE, DEM_ERR_BLOW_UP (a move beyond skin / 2), or a rebuild
   when something would end more than skin / 2 from its last rebuild's place. */
DEM_FN int dem__predict3d(dem_system3d *s, const dem__work3d *wk, double dt) {
    const dem_spheres3d *p = &s->p;
    double h = 0.5 * dt, half = 0.5 * s->prm.skin, maxd = 0, maxstep = 0;
    int i, k, c, bad = 0;
    for (i = 0; i < p->n + s->w.n; ++i) {
        double v[3], x[3], d2 = 0, e2 = 0;
        if (i < p->n) {
            dem__v_of3d(p, i, v);
            dem__x_of3d(p, i, x);
            if (dem__flag3d(p, i) == DEM_FREE) {
                v[0] += h * (double)p->fx[i] / (double)p->mass[i];
                v[1] += h * (double)p->fy[i] / (double)p->mass[i];
                v[2] += h * (double)p->fz[i] / (double)p->mass[i];
            }
        } else {
            double dv[3];
            k = i - p->n;
            v[0] = (double)s->w.vx[k]; v[1] = (double)s->w.vy[k]; v[2] = (double)s->w.vz[k];
            x[0] = (double)s->w.px[k]; x[1] = (double)s->w.py[k]; x[2] = (double)s->w.pz[k];
            if (dem__wall_dv3d(&s->w, k, h, dv)) for (c = 0; c < 3; ++c) v[c] += dv[c];
        }
        for (c = 0; c < 3; ++c) {
            double ref = (double)(i < p->n ? wk->xref[3 * i + c] : wk->wref[3 * (i - p->n) + c]);
            double e = x[c] + dt * v[c] - ref;
            d2 += dt * dt * v[c] * v[c];
            e2 += e * e;
        }
        if (d2 > maxstep) maxstep = d2;
        if (e2 > maxd) maxd = e2;
        bad |= d2 != d2 || e2 != e2;
    }
    if (bad) return DEM_ERR_NON_FINITE;
    if (maxstep > half * half) return DEM_ERR_BLOW_UP;
    if (maxd > half * half) return dem__rebuild3d(s, wk);
    return DEM_OK;
}

/* Half a kick of sphere i. */
DEM_FN void dem__kick3d(dem_spheres3d *p, int i, double h) {
    double im = h / (double)p->mass[i], ii = h / (double)p->inertia[i];
    p->vx[i] += (dem_real)(im * (double)p->fx[i]);
    p->vy[i] += (dem_real)(im * (double)p->fy[i]);
    p->vz[i] += (dem_real)(im * (double)p->fz[i]);
    p->wx[i] += (dem_real)(ii * (double)p->tx[i]);
    p->wy[i] += (dem_real)(ii * (double)p->ty[i]);
    p->wz[i] += (dem_real)(ii * (double)p->tz[i]);
}

DEM_FN void dem__wall_kick3d(dem_walls3d *w, int k, double h) {
    double dv[3];
    if (!dem__wall_dv3d(w, k, h, dv)) return;
    w->vx[k] += (dem_real)dv[0]; w->vy[k] += (dem_real)dv[1]; w->vz[k] += (dem_real)dv[2];
}

/* q <- exp(dt omega / 2) q, renormalised: the exact rotation at constant
   omega over dt (the free flow of a sphere, whose inertia is isotropic). */
DEM_FN void dem__rotate3d(dem_spheres3d *p, int i, double dt) {
    double w[3], q[4], e[4], out[4], om, half, k, nn;
    int h;
    dem__w_of3d(p, i, w);
    dem__q_of3d(p, i, q);
    om = sqrt(dem__dot3(w, w));
    half = 0.5 * om * dt;
    /* sin(half) / om without dividing by a small om */
    k = half < 1e-4 ? 0.5 * dt * (1 - half * half / 6) : sin(half) / om;
    e[0] = cos(half); e[1] = k * w[0]; e[2] = k * w[1]; e[3] = k * w[2];
    dem__qmul(e, q, out);
    nn = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
    for (h = 0; h < 4; ++h) out[h] /= nn;
    p->qw[i] = (dem_real)out[0]; p->qx[i] = (dem_real)out[1]; p->qy[i] = (dem_real)out[2]; p->qz[i] = (dem_real)out[3];
}

/* One velocity Verlet step of dt (see THE 3D INTEGRATOR above):
     v += dt/2 F/m, omega += dt/2 T/I;  x += dt v, q <- exp(dt omega) q;
     F, T = F(x, q, v, omega);  v += dt/2 F/m, omega += dt/2 T/I
   Statuses as dem_step's: before anything moves (nothing changed) the
   views', DEM_ERR_BAD_PARAMS, DEM_ERR_BAD_STEP, DEM_ERR_WORK_SIZE,
   DEM_ERR_NOT_PREPARED, DEM_ERR_UNSTABLE, DEM_ERR_NO_STABLE_STEP,
   DEM_ERR_NON_FINITE and DEM_ERR_BLOW_UP (a move beyond skin / 2), the
   rebuild's DEM_ERR_CAPACITY, DEM_ERR_BAD_STATE, DEM_ERR_BAD_BOND; after
   moving (state kept for inspection): DEM_ERR_NON_FINITE, DEM_ERR_BLOW_UP
   (an overlap beyond the smaller radius), DEM_ERR_CAPACITY (broken_list
   full; every break counted), DEM_ERR_BAD_BOND, DEM_ERR_NOT_PREPARED. */
DEM_FN int dem_step3d(dem_system3d *s, double dt) {
    dem__work3d wk;
    dem_spheres3d *p;
    dem_walls3d *w;
    double h = 0.5 * dt;
    dem_real z = 0;
    int i, k, st = dem__step_ready3d(s, dt, &wk);
    if (st) return st;
    if ((st = dem__predict3d(s, &wk, dt)) != DEM_OK) return st;
    p = &s->p; w = &s->w;
    for (i = 0; i < p->n; ++i) {
        if (dem__flag3d(p, i) == DEM_FREE) dem__kick3d(p, i, h);
        p->x[i] += (dem_real)(dt * (double)p->vx[i]);
        p->y[i] += (dem_real)(dt * (double)p->vy[i]);
        p->z[i] += (dem_real)(dt * (double)p->vz[i]);
        dem__rotate3d(p, i, dt);
        z += dem__nan_unless_finite(p->x[i]) + dem__nan_unless_finite(p->y[i]) + dem__nan_unless_finite(p->z[i]) +
             dem__nan_unless_finite(p->qw[i]) + dem__nan_unless_finite(p->qx[i]) + dem__nan_unless_finite(p->qy[i]) +
             dem__nan_unless_finite(p->qz[i]);
    }
    for (k = 0; k < w->n; ++k) {
        dem__wall_kick3d(w, k, h);
        w->px[k] += (dem_real)(dt * (double)w->vx[k]);
        w->py[k] += (dem_real)(dt * (double)w->vy[k]);
        w->pz[k] += (dem_real)(dt * (double)w->vz[k]);
    }
    st = dem__forces3d(s, dt);
    for (i = 0; i < p->n; ++i) {
        if (dem__flag3d(p, i) == DEM_FREE) dem__kick3d(p, i, h);
        z += dem__nan_unless_finite(p->vx[i]) + dem__nan_unless_finite(p->vy[i]) + dem__nan_unless_finite(p->vz[i]) +
             dem__nan_unless_finite(p->wx[i]) + dem__nan_unless_finite(p->wy[i]) + dem__nan_unless_finite(p->wz[i]);
    }
    for (k = 0; k < w->n; ++k) {
        dem__wall_kick3d(w, k, h);
        z += dem__nan_unless_finite(w->px[k]) + dem__nan_unless_finite(w->py[k]) + dem__nan_unless_finite(w->pz[k]) +
             dem__nan_unless_finite(w->vx[k]) + dem__nan_unless_finite(w->vy[k]) + dem__nan_unless_finite(w->vz[k]);
    }
    if (z != 0 || !dem__forces_finite3d(s)) st = DEM_ERR_NON_FINITE;
    s->t += dt;
    return st;
}

/* ---- read-back ---- */

/* Energies, momenta and counters; *out untouched on a failure
   (DEM_ERR_BAD_BOND, DEM_ERR_NOT_PREPARED: an entry naming no sphere). */
DEM_FN int dem_get_stats3d(const dem_system3d *s, dem_stats3d *out) {
    const dem_spheres3d *p;
    dem_stats3d e;
    int i, k;
    if (dem__check_views3d(s) || !out) return DEM_ERR_INVALID_ARGUMENT;
    if (s->c.n < 0 || s->c.n > s->c.cap) return DEM_ERR_NOT_PREPARED;
    p = &s->p;
    memset(&e, 0, sizeof e);
    for (i = 0; i < p->n; ++i) {
        double m = (double)p->mass[i], in = (double)p->inertia[i], x[3], v[3], w[3], l[3];
        dem__x_of3d(p, i, x); dem__v_of3d(p, i, v); dem__w_of3d(p, i, w);
        e.kinetic += 0.5 * m * dem__dot3(v, v);
        e.rotational += 0.5 * in * dem__dot3(w, w);
        e.px += m * v[0]; e.py += m * v[1]; e.pz += m * v[2];
        dem__cross3(x, v, l);
        e.lx += m * l[0] + in * w[0]; e.ly += m * l[1] + in * w[1]; e.lz += m * l[2] + in * w[2];
    }
    for (k = 0; k < s->b.n; ++k) {
        dem__bond3d o;
        int a = s->b.i[k], c = s->b.j[k];
        if (s->b.broken[k]) continue;
        if (a < 0 || a >= p->n || c < 0 || c >= p->n || a == c) return DEM_ERR_BAD_BOND;
        dem__bond_eval3d(s, k, &o);
        e.bond += o.energy;
    }
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], bond = s->c.bond[k];
        dem__touch3d t;
        double ut2;
        if (a < 0 || a >= p->n || c >= p->n || c < -s->w.n || c == a || bond >= s->b.n) return DEM_ERR_NOT_PREPARED;
        if (c >= 0 && bond >= 0 && !s->b.broken[bond]) continue;
        if (!(c >= 0 ? dem__pair_touch3d(s, a, c, &t) : dem__wall_touch3d(s, a, -1 - c, &t))) continue;
        ut2 = (double)s->c.utx[k] * (double)s->c.utx[k] + (double)s->c.uty[k] * (double)s->c.uty[k] +
              (double)s->c.utz[k] * (double)s->c.utz[k];
        e.contact += 0.5 * s->prm.contact_kn * t.ov * t.ov + 0.5 * s->prm.contact_kt * ut2;
    }
    e.total = e.kinetic + e.rotational + e.bond + e.contact;
    e.n_touching = s->n_touching; e.n_broken = s->n_broken; e.n_broken_total = s->n_broken_total;
    e.rebuilds = s->rebuilds; e.t = s->t;
    *out = e;
    return DEM_OK;
}

#undef DEM__STATUS_LIST
#undef DEM__PI
#undef DEM__TWO_PI
#undef DEM__SQRT3
#undef DEM__LINE
#undef DEM__ALIGN
#undef DEM__TRACK_ANGLES
#undef DEM__BOND_BLOCK
#undef DEM__RESTRICT
#undef DEM__SSE2
#undef DEM__AVX2
#undef DEM__THREADS
#undef DEM__OMP
#undef DEM__BLK3D
#undef DEM__QROT_LANE
#undef DEM__OMP_MIN
#undef DEM__STATE_TAG
#undef DEM__STATE_HEAD

#endif /* DEM_H */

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
