/* crush_fluid.c - the crushing scene of examples/crush.c inside a D2Q9
   lattice Boltzmann gas, coupled both ways (the paper's Figure 7).

   THE SCENE
   The crush sample of examples/crush.c, built by the same code
   (examples/crush_scene.h): 2006 bonded disks of radius r = 1 in 68 hex
   rows, 5824 bonds with seeded strength factors (seed 1, spread 0.3), two
   plates closing at 0.05 each, the same mechanics, the same diffusion in
   the coal and the same exposure rules (--exposure paper or cells; crush.c
   derives both). What changes: the environment of the exposed particles is
   no longer a perfect sink but the gas of a D2Q9 lattice Boltzmann fluid
   (lbm.h) around and through the sample, and the gas pushes on the disks.

   THE FLUID BOX
   x from -margin to 60 + margin (margin 10 r), y between the plates; one
   lattice cell = dx = 0.5 r (a disk is 2 cells in radius), 161 x 239
   cells. Cell (i, j) has its centre at (-margin + i dx, (j - 1/2) dx).
   Left and right edges: LBM_EDGE_PRESSURE at rho = rho0 = 1 on both
   (ambient pressure; an open outflow would need a pressure edge or a body
   force on the other side anyway, and two pressure edges keep the level
   fixed symmetrically and stably); what crosses them is counted in
   lbm_grid.outflow[0], [1]. Top and bottom (y is periodic in lbm.h): the
   plates are rows of LBM_SOLID cells that follow the DEM walls: a cell
   whose centre lies beyond a plate line is solid (resting half-way
   bounce-back: the wall sits half a cell outside the last fluid row; the
   plates' own speed, 0.05 m/s = 1.7e-4 lattice units, is not given to the
   gas). When a plate covers a cell, lbm_cover_cell turns it solid: the
   cell's excess mass rho - rho0 (its coal gas) goes to the next cell inward
   and its rho0 (ambient gas in the plate's volume) to a ledger, so no coal
   gas is lost or created by the moving plates.

   UNITS (dem.h's SI as in crush.c: r = 1 m, time in s; lbm.h's unit helpers)
   dx = 0.5 m, lattice dt = --lbm-every x dt_mech (default 1: one lattice
   step per mechanical step, 0.0017161 s). Gas viscosity nu = 24 m^2/s ->
   tau = lbm_tau_from_nu(nu, dx, dt) = 0.994 (TRT, Lambda 1/4).
   Velocities: u_lattice = lbm_to_lattice_velocity(u, dx, dt) (the disks'
   v and omega dt go to lbm_disks), the lattice velocity unit dx / dt is
   291.4 m/s, the sound speed 168 m/s (the longitudinal wave speed of the
   lattice of disks is 124 m/s). A lattice mass unit (rho = 1 on one cell)
   is rho_gas dx^2 of DEM mass, rho_gas = 1e-3 of the disks' density (a
   light gas); so a lattice force is rho_gas dx^3 / dt^2 = 42.5 N, a
   lattice torque rho_gas dx^4 / dt^2 = 21.2 N m. tau and the highest Mach
   number are printed; the run fails if Mach >= 0.1.

   THE GAS: c_env AND WHERE THE DESORBED GAS ENTERS
   Concentration and fluid density: c_env = (rho - rho0) / rho_scale,
   rho_scale = 0.1 (a fluid 0.1 denser than ambient is in equilibrium with
   coal at c = 1; c and c_env are both amounts per unit area, so an amount
   N of gas is N rho_scale / dx^2 of lattice mass). Every step, for each
   exposed particle, the fluid-like cells whose centre lies within R + 1
   cells of the disk's centre are its neighbourhood, each weighted by its
   uncovered fraction 1 - eps (eps from lbm_psm_map; cells fully inside a
   disk weigh 0); c_env is the weighted mean of (rho - rho0) / rho_scale
   there (lbm_sample), and the particle's release of the step (coaldiff.h's
   own, p.released_each: dt k_env (c - c_env) for the Euler step, whatever
   the method) is added to those cells in proportion to the weights
   (lbm_release). So gas enters the pores and cracks next to the face it
   leaves from and the open gas outside the sample; where gas accumulates
   (a narrow crack, the gap along a plate) c_env rises and the particle
   desorbs more slowly; a negative release (fluid richer than the coal)
   re-adsorbs.

   MOVING DISKS AND THE FLUID FORCE
   All disks are LBM_PARTIAL disks: lbm_psm_update (lbm_psm_map's bits,
   recomputed only where disks moved) before every lattice step
   with the DEM positions, velocities and spins; lbm_step returns the
   hydrodynamic force and torque on each (lbm_disks.fx, fy, torque),
   converted to DEM units, and handed to dem.h as the disks' external
   forces and torques (p.fx_ext, fy_ext, torque_ext): held over the next
   mechanical step, entering both of velocity Verlet's half kicks as the
   DEM forces do. With rho_gas = 1e-3 the fluid force on a disk stays below
   ~1 N against bond forces ~100 N: the gas hardly loads the sample (as in
   a real gas); --rho-gas raises it. So, unlike in crush.c, the gas does
   move the disks, and a different exposure rule can move the cracks.

   THE DISKS' BOUNDARY (--fluid-boundary psm | ibb)
   psm (the default, described above): partially saturated cells. ibb:
   interpolated bounce-back (lbm_ibb_map before every lattice step, linear
   Bouzidi with the moving-wall term; the force by the Galilean-invariant
   momentum exchange measured from the rest state rho0 = 1): each disk's
   cells (centre inside) are LBM_SOLID, owned by the disk; a cell a disk
   leaves is refilled at the mean density of its fluid neighbours, one it
   covers loses its gas, and the links' interpolation is not conservative:
   lbm_grid.ibb_mass counts all of it, so the budget below reads
   in_particles + in_fluid + outflow - made = initial, with made the coal
   gas the interpolated walls made or lost (ibb_mass, the ambient rho0 of
   the cells the disks took or gave back taken off), printed at the end. A
   plate row over a disk's cell takes the cell from the disk; a plate
   covering a cell next to a disk's hands its excess to the nearest fluid
   cell inward (fluid_inward). The lattice of the default run gives a disk R = 2 cells,
   below what interpolated bounce-back needs (about 4): the disks' solid
   cells fill the bonded sample except for the pores, isolated cells of a
   few per disk, so the gas reaches a particle inside the sample only
   through the cracks that open wider than a cell: a particle exposed by a
   narrower one has no gas cell within reach (lbm_release would refuse it:
   LBM_ERR_NO_FLUID), so its c_env is its own c and it releases nothing
   until the crack opens. The checkpoint names the method; a run resumes
   only with the one it was made with.

   ORDER OF ONE STEP: cd_advance (Euler, dt_mech; each particle's release
   in released_each) -> those releases into the fluid -> dem_step (the
   fluid force as external forces) -> broken bonds (cd_open_links) -> plates rows,
   lbm_psm_update (or lbm_ibb_map), lbm_step (every --lbm-every steps) -> c_env from the fluid.

   CONSERVATION (checked at every CSV row)
     in_particles = cd_get_stats' held, in_fluid = sum over fluid-like cells
     of (rho - rho0) minus its value at t = 0, times dx^2 / rho_scale,
     outflow = (outflow[0] + outflow[1]) dx^2 / rho_scale;
     in_particles + in_fluid + outflow = initial amount.
   in_fluid is "the fluid's mass minus the initial fluid mass" with the
   background rho0 taken off cell by cell before summing; the second figure
   printed takes lbm_get_stats' mass instead. Fails if worse than 1e-10.

   CHECKS (as crush.c's, exit code 2 with one sentence naming the options
   and values; work and memory before anything is allocated for the gas)
     crush.c's, with one diffusion system; tau from --nu, --cell and the
     lattice step in [0.505, 50]; --lbm-every at most the mechanical steps;
     the lattice at most 4e6 cells (about 0.7 GB) and 5e9 cell updates
     (cells x lattice steps, 9 x the default run) unless --force. Every file
     and stdout are checked when closed (exit code 1 with the file named).

   OUTPUTS (in --out, default out/)
     crush_fluid_gas.csv   t,in_particles,in_fluid,outflow,broken_bonds,max_speed
                           every 0.25 (amounts in coaldiff units, max_speed: the
                           highest fluid |u|, m/s)
     fig7_velocity.png     fluid speed |u| at t = 10, 20, 25 (sup_colormap, one
                           scale, colour bar), disk centres as dots, broken bonds
                           as white crack faces, plates grey
     crush_fluid_grid_NNNN.vti, crush_fluid_particles_NNNN.vtu,
     crush_fluid_bonds_NNNN.vtu, crush_fluid.pvd  every 2.5, VTK XML with raw
                                     binary data, one time series in the .pvd:
                                     the lattice as ImageData cells (density,
                                     velocity 3-vector in m/s, speed,
                                     solid_fraction, cell_type), the disks as
                                     crush.c's (plus fluid_force, fluid_torque
                                     3-vectors) and the bonds. With
                                     --vtk-format legacy instead (no series):
     crush_fluid_grid_NNNN.vtk       STRUCTURED_POINTS, cell data density,
                                     speed, solid_fraction, every 2.5
     crush_fluid_particles_NNNN.vtk  POLYDATA disks: radius, concentration,
                                     c_env, exposed, fluid_force
   Stop and resume as crush.c's (examples/crush_restart.h; the checkpoint
   holds the gas too: out/crush_fluid.ckpt).
   Progress with an ETA on stderr; --help lists the options; the cost split
   of the run (DEM, diffusion, coupling, lbm_step) at the end, also as
   bench: lines.

   RESULT (defaults, gcc -O2; 14568 mechanical and lattice steps). tau
   0.994, highest Mach number 0.005. At t = 25: 15.6 % of the gas still in
   the coal, 7.6 % in the fluid, 76.8 % gone out through the edges (38.6 %
   left, 38.2 % right), against 91.3 % released in crush.c, whose
   environment is a perfect sink (here c_env reaches 0.32 next to exposed
   faces). Bonds: 0 broken at t = 10, 159 at t = 20, 1117 at t = 25
   (crush.c: 0, 154, 1078: the gas force, below 0.9 N per disk, moves the
   crack pattern a little, not its picture). Worst budget error 5.4e-14
   (5.1e-14 from lbm_get_stats' mass). Figure 7: at t = 10 the gas is
   fastest (~0.1 m/s) just outside the free sides, where it leaves the
   surface for the edges; at t = 20 at the mouths of the first cracks on
   the free sides; at t = 25 along the two shear bands and where they reach
   the free sides. Inside the sample the speed shown is that of the gas in
   the cells the disks cover, which moves with the solid: the hottest cells
   (up to 0.67 m/s) sit on fragments the failure throws sideways (the
   fastest disk moves at 0.59 m/s); in cells no disk covers the gas reaches
   0.10, 0.18 and 0.31 m/s at t = 10, 20, 25. The lattice dt sets the gas's
   sound speed (c_s = dx / (sqrt 3 dt) = 168 m/s here, its isothermal
   pressure p = c_s^2 rho): --lbm-every 2 halves it, needs twice the
   density excess to push the gas out and so gives a higher c_env.
   The two exposure rules (crush_fluid --exposure cells; crush.c derives
   the difference), in particles / in fluid / out, and broken bonds:
                t = 10                 t = 20                 t = 25
     paper   0.5428/0.0510/0.4061   0.3486/0.0456/0.6058   0.1563/0.0759/0.7679   0, 159, 1117
     cells   0.5234/0.0492/0.4274   0.3268/0.0479/0.6252   0.1387/0.0775/0.7839   0, 164, 1117
   The coal releases 0.019, 0.022 and 0.018 more under the cells rule
   (crush.c: 0.020, 0.024, 0.021 into a perfect sink); here the gas moves
   the disks, so the cracks differ a little (164 bonds against 159 at
   t = 20).

   NOTES ON THE HEADERS
   The plates are LBM_SOLID rows, not moving walls: lbm.h gives each
   labelled wall its own velocity (obstacle_ux, obstacle_uy), which this
   scene does not use.
*/
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coaldiff.h"
#include "../dem.h"
#include "../lbm.h"
#include "support/cli.h"
#include "support/fs.h"
#include "support/png.h"
#include "support/progress.h"
#include "support/vtk.h"
#include "support/checkpoint.h"

#define SQRT3 1.7320508075688772
#define PI 3.14159265358979323846
#define N_SNAP 3
#define REACH 1 /* a disk's gas neighbourhood: cells within its radius + REACH cells (lbm_release) */
#define MAX_FRAMES 10000
#define LATTICE_CELLS_LIMIT 4e6
#define LATTICE_WORK_LIMIT 5e9

#include "crush_scene.h"
#include "crush_restart.h"

typedef struct options {
    crush_run r;
    double cell, margin, nu, rho_scale, rho_gas;
    int lbm_every;
    const char *boundary;  /* --fluid-boundary: "psm" or "ibb" */
    int ibb;               /* 1: interpolated bounce-back disks */
} options;

static const double snap_t[N_SNAP] = {10, 20, 25};

/* ---- the gas: D2Q9 lattice (lbm.h) ------------------------------------------ */

typedef struct fluid {
    int nx, ny;
    double dx, dt, xlo, ylo;   /* cell size and lattice step in DEM units; centre of cell (0, 0) */
    double rho0, rho_scale, rho_gas;
    double mu, fu, tu;          /* DEM mass of a lattice mass unit; DEM force, torque per lattice unit */
    lbm_real *frac;
    unsigned char *type;
    int *owner;
    lbm_grid g;
    lbm_disks d;
    lbm_real *X, *Y, *R, *VX, *VY, *OM, *FX, *FY, *TQ; /* the disks in lattice units */
    double *ffx, *ffy, *ftq;    /* fluid force and torque on each disk, DEM units */
    double *rel;                /* each particle's release in the last diffusion step (coaldiff.h) */
    lbm_real *amount;           /* the same as lattice mass (0: none), for lbm_release */
    unsigned char *active;      /* exposed particles, whose c_env lbm_sample reads */
    lbm_real *excess;           /* lbm_sample's mean rho - rho0 next to each particle */
    long *cell;                 /* lbm_release's source list */
    lbm_real *dm;
    size_t cap_src;
    double m0, e0;              /* lattice mass and fluid_excess at t = 0 */
    double ambient_removed;     /* rho0 of every cell a plate covered (ambient gas, not coal gas) */
    double injected;            /* coal gas put into the fluid, in coaldiff amounts */
    /* --fluid-boundary ibb: the disks as interpolated bounce-back walls (lbm_ibb_map) */
    int ibb;
    lbm_ibb b;
    double ibb0, nf0;           /* g.ibb_mass and the fluid-like cells at t = 0 */
    void *track;                /* lbm_psm_update's block (zeroed: the first call maps in full) */
    size_t track_bytes;
    void *hood;                 /* lbm_sample_keep's record of the neighbourhoods, which the next
                                   lbm_release_kept releases into (zeroed: it walks them) */
    size_t hood_bytes;
} fluid;

/* density of a fluid-like cell from the stored populations */
static double cell_rho(const fluid *fl, size_t c) {
    double r = 0;
    lbm_real f[9];
    int i;
    lbm_populations(&fl->g, (long)c, f);
    for (i = 0; i < 9; ++i) r += (double)f[i];
    return r;
}

/* Interpolated bounce-back: the cell inward of (i, j) a plate covers may be a disk's
   (solid; a column through a hex row of touching disks can be solid all the way): the
   excess goes to the nearest fluid cell in the nearest row inward that has one within
   8 columns, the nearer column first, the left one first (-1: none, which lbm_cover_cell
   refuses). */
static long fluid_inward(const fluid *fl, int i, int j, int step) {
    int jn, w, sg;
    for (jn = j + step; jn > 0 && jn < fl->ny - 1; jn += step)
        for (w = 0; w <= 8; ++w)
            for (sg = -1; sg <= 1; sg += 2) {
                int ii = i + sg * w;
                long cn = (long)ii + (long)fl->nx * jn;
                if (ii >= 0 && ii < fl->nx && fl->type[cn] != LBM_SOLID) return cn;
            }
    return -1;
}

/* Plates: cells whose centre lies beyond a DEM plate line are LBM_SOLID (rows 0
   and ny - 1 always). A cell a plate covers becomes solid with lbm_cover_cell: its
   excess mass (rho - rho0) goes to the next cell inward, its rho0 to the ambient
   ledger. Returns an lbm status (LBM_ERR_INVALID_ARGUMENT when the plates met). */
static int fluid_plates(fluid *fl, double y_lo, double y_hi) {
    int i, j, st;
    for (j = 0; j < fl->ny; ++j) {
        double yc = fl->ylo + j * fl->dx;
        if (!(j == 0 || j == fl->ny - 1 || yc < y_lo || yc > y_hi)) continue; /* a row inside the plates */
        for (i = 0; i < fl->nx; ++i) {
            size_t c = (size_t)i + (size_t)fl->nx * (size_t)j;
            if (fl->type[c] != LBM_SOLID) {
                int step = yc < 0.5 * (y_lo + y_hi) ? 1 : -1, jn = j + step;
                long cn = (long)i + (long)fl->nx * jn;
                if (fl->ibb && fl->type[cn] == LBM_SOLID) cn = fluid_inward(fl, i, j, step);
                if ((st = lbm_cover_cell(&fl->g, fl->type, (long)c, cn, (lbm_real)fl->rho0)) != LBM_OK) return st;
                fl->ambient_removed += fl->rho0;
            } else if (fl->ibb && fl->owner[c] >= 0) {
                fl->owner[c] = -1; /* a disk's cell beyond the plate line: the plate's from now on */
            }
        }
    }
    return LBM_OK;
}

/* The disks, from the DEM state, in lattice units; then the partially saturated map. */
static int fluid_map(fluid *fl, const scene *sc) {
    /* lengths times 1 / dx, velocities times dt / dx (lbm_to_lattice_velocity's u dt / dx):
       two divisions in all, the same bits as dividing for a cell of a power of two */
    double inv = 1 / fl->dx, vs = fl->dt / fl->dx;
    int i;
    for (i = 0; i < sc->np; ++i) {
        fl->X[i] = (lbm_real)((sc->x[i] - fl->xlo) * inv);
        fl->Y[i] = (lbm_real)((sc->y[i] - fl->ylo) * inv);
        fl->R[i] = (lbm_real)(sc->rad[i] * inv);
        fl->VX[i] = (lbm_real)(sc->vx[i] * vs);
        fl->VY[i] = (lbm_real)(sc->vy[i] * vs);
        fl->OM[i] = (lbm_real)(sc->om[i] * fl->dt);
    }
    if (fl->ibb) return lbm_ibb_map(&fl->g, &fl->d, fl->type, fl->owner, &fl->b);
    /* the map recomputed where the disks moved (the same bits as lbm_psm_map) */
    return lbm_psm_update(&fl->g, &fl->d, fl->type, fl->frac, fl->owner, fl->track, fl->track_bytes);
}

/* 1 when a fluid cell lies within disk q's neighbourhood (its radius + REACH cells:
   lbm_release's and lbm_sample's cells) or at its centre, as lbm.h tests them */
static int fluid_near(const fluid *fl, int q) {
    double X = (double)fl->X[q], Y = (double)fl->Y[q], R = (double)fl->R[q] + REACH;
    int i0 = (int)floor(X - R), i1 = (int)ceil(X + R), j0 = (int)floor(Y - R), j1 = (int)ceil(Y + R), i, j;
    long ci = (long)floor(X + 0.5), cj = (long)floor(Y + 0.5);
    if (i0 < 0) i0 = 0;
    if (j0 < 0) j0 = 0;
    if (i1 > fl->nx - 1) i1 = fl->nx - 1;
    if (j1 > fl->ny - 1) j1 = fl->ny - 1;
    for (j = j0; j <= j1; ++j)
        for (i = i0; i <= i1; ++i)
            if (!((i - X) * (i - X) + (j - Y) * (j - Y) > R * R) && fl->type[(size_t)i + (size_t)fl->nx * (size_t)j] != LBM_SOLID)
                return 1;
    return ci >= 0 && ci < fl->nx && cj >= 0 && cj < fl->ny && fl->type[(size_t)ci + (size_t)fl->nx * (size_t)cj] != LBM_SOLID;
}

/* c_env of every exposed particle from the gas next to it (lbm_sample: the
   weighted mean density excess of its neighbourhood), c_env = (rho - rho0) /
   rho_scale; 0 for the others. Returns an lbm status. */
static int fluid_cenv(fluid *fl, scene *sc) {
    int i, st;
    for (i = 0; i < sc->np; ++i) fl->active[i] = sc->role[i] == CD_EXPOSED;
    st = lbm_sample_keep(&fl->g, &fl->d, REACH, (lbm_real)fl->rho0, fl->active, fl->excess, fl->hood, fl->hood_bytes);
    if (st != LBM_OK) return st;
    for (i = 0; i < sc->np; ++i) sc->cenv[i] = (double)fl->excess[i] / fl->rho_scale;
    /* interpolated bounce-back: a particle a crack narrower than a cell exposes has no gas
       cell within reach; c_env = its own c, so it releases nothing until the crack opens */
    for (i = 0; fl->ibb && i < sc->np; ++i)
        if (fl->active[i] && !fluid_near(fl, i)) sc->cenv[i] = sc->c[i];
    return LBM_OK;
}

/* The amount each exposed particle released in the last diffusion step
   (fl->rel, coaldiff.h's released_each) into the fluid around it (lbm_release),
   as lattice mass, amount rho_scale / dx^2. Call AFTER cd_advance, before the
   particles move. Returns an lbm status. */
static int fluid_sources(fluid *fl, const scene *sc) {
    double conv = fl->rho_scale / (fl->dx * fl->dx), before = fl->g.added;
    int i, st;
    for (i = 0; i < sc->np; ++i)
        fl->amount[i] = (lbm_real)(sc->role[i] == CD_EXPOSED && sc->kenv[i] > 0 ? fl->rel[i] * conv : 0);
    st = lbm_release_kept(&fl->g, &fl->d, REACH, fl->amount, fl->cell, fl->dm, fl->cap_src, fl->hood, fl->hood_bytes);
    if (st) return st;
    fl->injected += (fl->g.added - before) / conv;
    return LBM_OK;
}

/* sum over fluid-like cells of rho - rho0: the fluid's mass minus rho0 per
   cell, the background taken off cell by cell before the sum (so that the
   coal gas, ~1e-3 of each cell, keeps its digits) */
static double fluid_excess(const fluid *fl) {
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    double e = 0;
    for (c = 0; c < n; ++c)
        if (fl->type[c] != LBM_SOLID) e += cell_rho(fl, c) - fl->rho0;
    return e;
}

/* coal gas in the fluid and out of it, in coaldiff amounts */
static double fluid_gas(const fluid *fl) {
    return (fluid_excess(fl) - fl->e0) * fl->dx * fl->dx / fl->rho_scale;
}
/* the same from lbm_get_stats' compensated mass (for the record) */
static double fluid_mass(const fluid *fl) {
    lbm_stats s;
    lbm_get_stats(&fl->g, &s);
    return s.mass;
}
/* the fluid-like cells */
static double fluid_cells(const fluid *fl) {
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    double k = 0;
    for (c = 0; c < n; ++c) k += fl->type[c] != LBM_SOLID;
    return k;
}
static double fluid_gas_lbm_mass(const fluid *fl) {
    if (fl->ibb) /* the ambient rho0 of the cells the disks took or gave back off too */
        return (fluid_mass(fl) - fl->m0 + fl->rho0 * (fl->nf0 - fluid_cells(fl))) * fl->dx * fl->dx / fl->rho_scale;
    return (fluid_mass(fl) - (fl->m0 - fl->ambient_removed)) * fl->dx * fl->dx / fl->rho_scale;
}
/* The coal gas interpolated bounce-back created (> 0) or destroyed, in coaldiff amounts:
   the mass its links made and the refilled cells brought (g.ibb_mass), less the covered
   cells' mass, each cell's ambient rho0 taken off (the disks' net cells: the fluid-like
   cells lost that the plates did not take); 0 for the PSM. */
static double fluid_ibb_gas(const fluid *fl) {
    if (!fl->ibb) return 0;
    return (fl->g.ibb_mass - fl->ibb0 + fl->rho0 * (fl->nf0 - fluid_cells(fl)) - fl->ambient_removed) * fl->dx * fl->dx /
           fl->rho_scale;
}
static double fluid_out(const fluid *fl) {
    return (fl->g.outflow[0] + fl->g.outflow[1]) * fl->dx * fl->dx / fl->rho_scale;
}

static void fluid_free(fluid *fl) {
    void *v[] = {fl->g.work, fl->frac, fl->type, fl->owner, fl->X, fl->Y, fl->R, fl->VX, fl->VY, fl->OM,
                 fl->FX, fl->FY, fl->TQ, fl->ffx, fl->ffy, fl->ftq, fl->rel, fl->amount, fl->active,
                 fl->excess, fl->cell, fl->dm, fl->b.cell, fl->b.dir, fl->b.q, fl->b.disk, fl->b.save, fl->track,
                 fl->hood};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
}

/* The lattice: x from -margin to width + margin, y between the plates, cells of dx = --cell. */
static void fluid_size(const options *o, const scene *sc, int *nx, int *ny) {
    *nx = (int)floor((sc->width + 2 * o->margin) / o->cell + 0.5) + 1;
    *ny = (int)ceil(sc->h0 / o->cell) + 2;
}

static int fluid_build(fluid *fl, const scene *sc, const options *o, double dt_mech) {
    int fail = 0, st;
    size_t n, np = (size_t)sc->np;
    long where;
    memset(fl, 0, sizeof *fl);
    fl->dx = o->cell;
    fl->dt = dt_mech * o->lbm_every;
    fl->rho0 = 1;
    fl->rho_scale = o->rho_scale;
    fl->rho_gas = o->rho_gas;
    fl->xlo = -o->margin;
    /* cell 0's centre half a cell below the bottom plate: the half-way wall is the plate */
    fl->ylo = -0.5 * fl->dx;
    fluid_size(o, sc, &fl->nx, &fl->ny);
    /* a lattice mass unit is rho_gas dx^2 of DEM mass; force and torque units follow */
    fl->mu = fl->rho_gas * fl->dx * fl->dx;
    fl->fu = fl->mu * fl->dx / (fl->dt * fl->dt);
    fl->tu = fl->fu * fl->dx;
    n = lbm_cells(fl->nx, fl->ny);
    if (n == 0) return LBM_ERR_INVALID_ARGUMENT;
    fl->g = lbm_default_grid();
    fl->g.work_bytes = lbm_work_bytes(fl->nx, fl->ny);
    fl->g.work = xcalloc(fl->g.work_bytes, 1, &fail);
    fl->frac = xcalloc(n, sizeof(lbm_real), &fail);
    fl->type = xcalloc(n, 1, &fail);
    fl->owner = xcalloc(n, sizeof(int), &fail);
    fl->X = xcalloc(np, sizeof(lbm_real), &fail); fl->Y = xcalloc(np, sizeof(lbm_real), &fail);
    fl->R = xcalloc(np, sizeof(lbm_real), &fail); fl->VX = xcalloc(np, sizeof(lbm_real), &fail);
    fl->VY = xcalloc(np, sizeof(lbm_real), &fail); fl->OM = xcalloc(np, sizeof(lbm_real), &fail);
    fl->FX = xcalloc(np, sizeof(lbm_real), &fail); fl->FY = xcalloc(np, sizeof(lbm_real), &fail);
    fl->TQ = xcalloc(np, sizeof(lbm_real), &fail);
    fl->ffx = xcalloc(np, sizeof(double), &fail); fl->ffy = xcalloc(np, sizeof(double), &fail);
    fl->ftq = xcalloc(np, sizeof(double), &fail);
    fl->rel = xcalloc(np, sizeof(double), &fail);
    fl->amount = xcalloc(np, sizeof(lbm_real), &fail);
    fl->active = xcalloc(np, 1, &fail);
    fl->excess = xcalloc(np, sizeof(lbm_real), &fail);
    fl->track_bytes = lbm_psm_track_bytes(fl->nx, fl->ny, sc->np);
    fl->track = xcalloc(fl->track_bytes, 1, &fail);
    if (fail) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm_attach(&fl->g, fl->nx, fl->ny, fl->type)) != LBM_OK) return st;
    fl->g.collision = LBM_TRT;
    fl->g.tau = (lbm_real)lbm_tau_from_nu(o->nu, fl->dx, fl->dt);
    fl->g.left.kind = LBM_EDGE_PRESSURE; fl->g.left.rho = (lbm_real)fl->rho0; fl->g.left.uy = 0;
    fl->g.right.kind = LBM_EDGE_PRESSURE; fl->g.right.rho = (lbm_real)fl->rho0; fl->g.right.uy = 0;
    fl->d = lbm_default_disks();
    fl->d.n = sc->np;
    fl->d.x = fl->X; fl->d.y = fl->Y; fl->d.r = fl->R;
    fl->d.vx = fl->VX; fl->d.vy = fl->VY; fl->d.omega = fl->OM;
    fl->d.fx = fl->FX; fl->d.fy = fl->FY; fl->d.torque = fl->TQ;
    fl->ibb = o->ibb;
    fl->b = lbm_default_ibb();
    fl->g.rho_wall = (lbm_real)fl->rho0; /* the rest state the disks' forces are measured from (ibb) */
    if (fl->ibb) { /* the link list, as long as the disks need wherever they move (the radii as fluid_map sets them) */
        size_t cap;
        int i;
        for (i = 0; i < sc->np; ++i) fl->R[i] = (lbm_real)(sc->rad[i] / fl->dx);
        cap = lbm_ibb_capacity(&fl->g, &fl->d);
        if (cap == 0) return LBM_ERR_INVALID_ARGUMENT;
        fl->b.cap = (long)cap;
        fl->b.cell = xcalloc(cap, sizeof(long), &fail);
        fl->b.dir = xcalloc(cap, 1, &fail);
        fl->b.q = xcalloc(cap, sizeof(lbm_real), &fail);
        fl->b.disk = xcalloc(cap, sizeof(int), &fail);
        fl->b.save = xcalloc(2 * cap, sizeof(lbm_real), &fail);
        if (fail) return LBM_ERR_INVALID_ARGUMENT;
        for (n = 0; n < lbm_cells(fl->nx, fl->ny); ++n) fl->owner[n] = -1;
    }
    {   /* the plate rows first (nothing to move yet), then the fluid at rest */
        int j, i;
        for (j = 0; j < fl->ny; ++j) {
            double yc = fl->ylo + j * fl->dx;
            int solid = j == 0 || j == fl->ny - 1 || yc < sc->wpy[0] || yc > sc->wpy[1];
            for (i = 0; i < fl->nx; ++i) fl->type[(size_t)i + (size_t)fl->nx * (size_t)j] = solid ? LBM_SOLID : LBM_FLUID;
        }
    }
    if ((st = fluid_map(fl, sc)) != LBM_OK) return st;
    if (fl->ibb) fl->g.ibb = &fl->b;
    /* the source list lbm_release needs at most (the radii do not change) */
    fl->cap_src = lbm_release_capacity(&fl->g, &fl->d, REACH);
    fl->cell = xcalloc(fl->cap_src, sizeof(long), &fail);
    fl->dm = xcalloc(fl->cap_src, sizeof(lbm_real), &fail);
    fl->hood_bytes = lbm_hood_bytes(&fl->g, &fl->d, REACH);
    fl->hood = xcalloc(fl->hood_bytes, 1, &fail);
    if (fail || fl->cap_src == 0 || fl->hood_bytes == 0) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm_init_uniform(&fl->g, (lbm_real)fl->rho0, 0, 0)) != LBM_OK) return st;
    if ((st = lbm_check(&fl->g, &where)) != LBM_OK) {
        fprintf(stderr, "crush_fluid: lbm_check at %ld\n", where);
        return st;
    }
    fl->m0 = fluid_mass(fl);
    fl->e0 = fluid_excess(fl);
    fl->ibb0 = fl->g.ibb_mass;
    fl->nf0 = fluid_cells(fl);
    return LBM_OK;
}

/* One lattice step: plates, disk map, step, forces back in DEM units.
   tm[0] += the coupling's time (plates, map), tm[1] += lbm_step's. */
static int fluid_step(fluid *fl, const scene *sc, double *tm) {
    int st, i;
    double t0 = sup_now(), t1;
    if ((st = fluid_plates(fl, sc->wpy[0], sc->wpy[1])) != LBM_OK) return st;
    if ((st = fluid_map(fl, sc)) != LBM_OK) return st;
    t1 = sup_now();
    st = lbm_step(&fl->g);
    tm[0] += t1 - t0;
    tm[1] += sup_now() - t1;
    if (st != LBM_OK) return st;
    for (i = 0; i < sc->np; ++i) {
        fl->ffx[i] = (double)fl->FX[i] * fl->fu;
        fl->ffy[i] = (double)fl->FY[i] * fl->fu;
        fl->ftq[i] = (double)fl->TQ[i] * fl->tu;
    }
    return LBM_OK;
}

/* ---- outputs ------------------------------------------------------------------- */

typedef struct snapshot {
    double t, y_lo, y_hi;
    double *x, *y, *speed; /* disk centres; fluid speed per cell in DEM units (-1: solid) */
    unsigned char *broken;
} snapshot;

/* speed (DEM units) and density of every cell; solid cells: speed -1, density 0 */
static int fluid_fields(const fluid *fl, double *speed, double *rho) {
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    lbm_real *r = malloc(sizeof(lbm_real) * n), *ux = malloc(sizeof(lbm_real) * n), *uy = malloc(sizeof(lbm_real) * n);
    double s = fl->dx / fl->dt;
    if (!r || !ux || !uy) { free(r); free(ux); free(uy); return 1; }
    lbm_moments(&fl->g, r, ux, uy);
    for (c = 0; c < n; ++c) {
        int solid = fl->type[c] == LBM_SOLID;
        if (speed) speed[c] = solid ? -1 : s * sqrt((double)ux[c] * ux[c] + (double)uy[c] * uy[c]);
        if (rho) rho[c] = solid ? 0 : (double)r[c];
    }
    free(r); free(ux); free(uy);
    return 0;
}

static int write_vtk(const char *dir, int frame, const scene *sc, const fluid *fl, double t) {
    char path[1024], title[128];
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    double *speed = malloc(sizeof(double) * n), *rho = malloc(sizeof(double) * n), *eps = malloc(sizeof(double) * n);
    double *exp_ = malloc(sizeof(double) * (size_t)sc->np), *fmag = malloc(sizeof(double) * (size_t)sc->np);
    int rc = 1, i;
    if (speed && rho && eps && exp_ && fmag && !fluid_fields(fl, speed, rho)) {
        const char *gn[] = {"density", "speed", "solid_fraction"};
        const double *gs[3];
        const char *pn[] = {"concentration", "c_env", "exposed", "fluid_force"};
        const double *ps[4];
        for (c = 0; c < n; ++c) {
            if (speed[c] < 0) speed[c] = 0;
            eps[c] = fl->type[c] == LBM_SOLID ? 1 : (double)fl->frac[c];
        }
        for (i = 0; i < sc->np; ++i) {
            exp_[i] = sc->role[i] == CD_EXPOSED;
            fmag[i] = sqrt(fl->ffx[i] * fl->ffx[i] + fl->ffy[i] * fl->ffy[i]);
        }
        gs[0] = rho; gs[1] = speed; gs[2] = eps;
        ps[0] = sc->c; ps[1] = sc->cenv; ps[2] = exp_; ps[3] = fmag;
        snprintf(title, sizeof title, "coaldiff crush_fluid gas, t = %.6g (DEM length and time units)", t);
        snprintf(path, sizeof path, "%s/crush_fluid_grid_%04d.vtk", dir, frame);
        rc = sup_vtk_grid(path, title, fl->nx, fl->ny, fl->xlo - 0.5 * fl->dx, fl->ylo - 0.5 * fl->dx, fl->dx, 3, gn, gs) != 0;
        if (!rc) {
            snprintf(title, sizeof title, "coaldiff crush_fluid particles, t = %.6g", t);
            snprintf(path, sizeof path, "%s/crush_fluid_particles_%04d.vtk", dir, frame);
            rc = sup_vtk_particles(path, title, sc->np, sc->x, sc->y, sc->rad, 4, pn, ps, 0, NULL, NULL) != 0;
        }
        if (rc) fprintf(stderr, "crush_fluid: cannot write %s\n", path);
    } else {
        fprintf(stderr, "crush_fluid: out of memory for VTK frame %d\n", frame);
    }
    free(speed); free(rho); free(eps); free(exp_); free(fmag);
    return rc;
}

/* One VTK XML frame: crush_fluid_grid_NNNN.vti (density, velocity, speed, solid
   fraction, cell type) and the disks and bonds (scene_write_vtu) with the
   fluid's force and torque on each disk. */
static int write_vtk_xml(const char *dir, int frame, const scene *sc, const fluid *fl, double t) {
    char path[1024], title[128];
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    double *speed = malloc(sizeof(double) * n), *rho = malloc(sizeof(double) * n), *eps = malloc(sizeof(double) * n);
    double *ux = malloc(sizeof(double) * n), *uy = malloc(sizeof(double) * n);
    lbm_real *r = malloc(sizeof(lbm_real) * n), *lx = malloc(sizeof(lbm_real) * n), *ly = malloc(sizeof(lbm_real) * n);
    int rc = 1;
    if (speed && rho && eps && ux && uy && r && lx && ly && !fluid_fields(fl, speed, rho)) {
        sup_vtk_array ga[5], pa[2];
        double s = fl->dx / fl->dt;
        lbm_moments(&fl->g, r, lx, ly);
        for (c = 0; c < n; ++c) {
            int solid = fl->type[c] == LBM_SOLID;
            if (speed[c] < 0) speed[c] = 0;
            eps[c] = solid ? 1 : (double)fl->frac[c];
            ux[c] = solid ? 0 : s * (double)lx[c];
            uy[c] = solid ? 0 : s * (double)ly[c];
        }
        ga[0] = sup_vtk_scalar("density", SUP_VTK_F64, rho);
        ga[1] = sup_vtk_vector("velocity", SUP_VTK_F64, ux, uy, NULL);
        ga[2] = sup_vtk_scalar("speed", SUP_VTK_F64, speed);
        ga[3] = sup_vtk_scalar("solid_fraction", SUP_VTK_F64, eps);
        ga[4] = sup_vtk_scalar("cell_type", SUP_VTK_U8, fl->type);
        snprintf(title, sizeof title, "coaldiff crush_fluid gas, t = %.17g (DEM length and time units)", t);
        snprintf(path, sizeof path, "%s/crush_fluid_grid_%04d.vti", dir, frame);
        rc = sup_vti_cells(path, title, fl->nx, fl->ny, fl->xlo - 0.5 * fl->dx, fl->ylo - 0.5 * fl->dx, fl->dx, 5,
                           ga) != 0;
        if (rc) fprintf(stderr, "crush_fluid: cannot write %s\n", path);
        pa[0] = sup_vtk_vector("fluid_force", SUP_VTK_F64, fl->ffx, fl->ffy, NULL);
        pa[1] = sup_vtk_vector("fluid_torque", SUP_VTK_F64, NULL, NULL, fl->ftq);
        if (!rc) rc = scene_write_vtu(sc, dir, "crush_fluid", frame, t, 2, pa);
    } else {
        fprintf(stderr, "crush_fluid: out of memory for VTK frame %d\n", frame);
    }
    free(speed); free(rho); free(eps); free(ux); free(uy); free(r); free(lx); free(ly);
    return rc;
}

/* crush_fluid.pvd: the grid, disk and bond files of every frame as one time series. */
static int write_pvd(const char *dir, int n, const double *times) {
    static const char *const stems[3] = {"crush_fluid_grid", "crush_fluid_particles", "crush_fluid_bonds"};
    static const char *const exts[3] = {"vti", "vtu", "vtu"};
    char path[1024];
    snprintf(path, sizeof path, "%s/crush_fluid.pvd", dir);
    if (sup_pvd_write(path, n, times, 3, stems, exts) != 0) {
        fprintf(stderr, "crush_fluid: cannot write %s\n", path);
        return 1;
    }
    return 0;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Figure 7: fluid speed at three times, disks as small dots, cracks white. */
static int write_fig7(const char *dir, const scene *sc, const fluid *fl, const snapshot *sn, int nsnap) {
    const double scale = 5.0, margin = 20, bar = 110;
    double x_lo = fl->xlo - 0.5 * fl->dx, x_hi = fl->xlo + (fl->nx - 0.5) * fl->dx;
    double y_lo = fl->ylo - 0.5 * fl->dx, y_hi = fl->ylo + (fl->ny - 0.5) * fl->dx, vmax = 0;
    int panel_w = (int)((x_hi - x_lo) * scale), panel_h = (int)((y_hi - y_lo) * scale);
    int w = (int)(nsnap * (panel_w + margin) + margin + bar), h = panel_h + (int)margin + 40;
    sup_image im = sup_image_alloc(w, h);
    char path[1024], label[96], label2[160];
    size_t n = lbm_cells(fl->nx, fl->ny), c;
    int k, i, j, st;
    double vtop = 0, *all = malloc(sizeof(double) * (n * (size_t)(nsnap > 0 ? nsnap : 1)));
    size_t na = 0;
    if (!im.rgb || !all) {
        fprintf(stderr, "crush_fluid: out of memory for fig7_velocity.png\n");
        free(all); sup_image_free(&im);
        return 1;
    }
    /* one colour scale for the three panels: up to the 99.5th percentile of the
       fluid speeds (a few cells beside fast-moving fragments would otherwise
       leave the rest dark); faster cells saturate red */
    for (k = 0; k < nsnap; ++k)
        for (c = 0; c < n; ++c)
            if (sn[k].speed[c] >= 0) {
                all[na++] = sn[k].speed[c];
                if (sn[k].speed[c] > vtop) vtop = sn[k].speed[c];
            }
    if (na > 0) {
        qsort(all, na, sizeof(double), cmp_double);
        vmax = all[(size_t)(0.995 * (double)(na - 1))];
    }
    free(all);
    if (!(vmax > 0)) vmax = 1;
    sup_fill(&im, 255, 255, 255);
    for (k = 0; k < nsnap; ++k) {
        const snapshot *s = &sn[k];
        double ox = margin + k * (panel_w + margin), oy = 40;
        int nbk = 0;
#define PX(xx) (ox + ((xx) - x_lo) * scale)
#define PY(yy) (oy + (y_hi - (yy)) * scale)
        for (i = 0; i < sc->nl; ++i) nbk += s->broken[i];
        snprintf(label, sizeof label, "t = %g  (%d broken)", s->t, nbk);
        sup_text(&im, (int)ox, 10, 2, label, 0, 0, 0);
        for (j = 0; j < fl->ny; ++j)
            for (i = 0; i < fl->nx; ++i) {
                double v = s->speed[(size_t)i + (size_t)fl->nx * (size_t)j];
                double xc = fl->xlo + i * fl->dx, yc = fl->ylo + j * fl->dx;
                int x0 = (int)floor(PX(xc - 0.5 * fl->dx)), x1 = (int)floor(PX(xc + 0.5 * fl->dx)) - 1;
                int y0 = (int)floor(PY(yc + 0.5 * fl->dx)), y1 = (int)floor(PY(yc - 0.5 * fl->dx)) - 1;
                unsigned char rgb[3];
                if (v < 0) { rgb[0] = rgb[1] = rgb[2] = 110; }
                else sup_colormap(v < vmax ? v / vmax : 1, rgb);
                sup_rect(&im, x0, y0, x1, y1, rgb[0], rgb[1], rgb[2]);
            }
        for (i = 0; i < sc->np; ++i) { /* the disks: small dark dots, half transparent */
            int px = (int)floor(PX(s->x[i]) + 0.5), py = (int)floor(PY(s->y[i]) + 0.5), a, b;
            for (a = -1; a <= 1; ++a)
                for (b = -1; b <= 1; ++b)
                    if (px + a >= 0 && px + a < im.w && py + b >= 0 && py + b < im.h)
                        sup_blend(&im, px + a, py + b, 0, 0, 0, (a == 0 || b == 0) ? 0.55 : 0.25);
        }
        for (i = 0; i < sc->nl; ++i) { /* broken bonds: the cell face they leave, white */
            double f[4];
            if (s->broken[i] && scene_crack_face(s->x, s->y, sc->li[i], sc->lj[i], f))
                sup_line(&im, PX(f[0]), PY(f[1]), PX(f[2]), PY(f[3]), 1.0, 255, 255, 255);
        }
#undef PX
#undef PY
    }
    sup_colorbar(&im, w - (int)bar + 20, 60, w - (int)bar + 45, 60 + panel_h / 2, 0, vmax, 6, "|u|");
    snprintf(label2, sizeof label2, "gas speed |u|\n(radius per\ntime unit)\nred: >= %.3g\n(99.5th\npercentile;\nmax %.3g)",
             vmax, vtop);
    sup_text(&im, w - (int)bar + 4, 80 + panel_h / 2, 1,
             label2, 0, 0, 0);
    sup_text(&im, w - (int)bar + 4, 200 + panel_h / 2, 1, "dots: disk\ncentres\nwhite: broken\nbonds\ngrey: plates\n\nleft, right:\npressure\nedges", 0, 0, 0);
    snprintf(path, sizeof path, "%s/fig7_velocity.png", dir);
    st = sup_png_write(path, &im);
    if (st) fprintf(stderr, "crush_fluid: cannot write %s\n", path);
    sup_image_free(&im);
    return st ? 1 : 0;
}

/* ---- the checks of the gas's options ---------------------------------------------- */

/* tau, the lattice steps and the lattice's size, before anything is allocated for
   the gas (crush_plan has set n_steps and dt). 0, or 2 after one sentence. */
static int fluid_check(const options *o, const scene *sc) {
    double dt = o->r.dt * o->lbm_every, tau = lbm_tau_from_nu(o->nu, o->cell, dt), cells, updates;
    long lattice_steps = o->r.n_steps / o->lbm_every;
    int nx, ny;
    if (o->lbm_every > o->r.n_steps) {
        fprintf(stderr, "crush_fluid: --lbm-every %d is more than the %ld mechanical steps of the run (--t-end %g, "
                "--dt-frac %g)\n", o->lbm_every, o->r.n_steps, o->r.t_end, o->r.dt_frac);
        return 2;
    }
    if (!(tau >= 0.505 && tau <= 50)) {
        fprintf(stderr, "crush_fluid: --nu %g with --cell %g and the lattice step %.5g s (--lbm-every %d x dt_mech) "
                "gives tau = %.6g (lbm_tau_from_nu), outside [0.505, 50]\n", o->nu, o->cell, dt, o->lbm_every, tau);
        return 2;
    }
    fluid_size(o, sc, &nx, &ny);
    cells = (double)nx * ny;
    updates = cells * (double)lattice_steps;
    if (!o->r.force && (cells > LATTICE_CELLS_LIMIT || updates > LATTICE_WORK_LIMIT)) {
        fprintf(stderr, "crush_fluid: --margin %g and --cell %g give a lattice of %d x %d = %.3g cells, stepped %ld "
                "times (--t-end %g, --dt-frac %g, --lbm-every %d): %.3g cell updates, above the limits of %.3g cells "
                "and %.3g updates (--force runs it anyway)\n", o->margin, o->cell, nx, ny, cells, lattice_steps,
                o->r.t_end, o->r.dt_frac, o->lbm_every, updates, LATTICE_CELLS_LIMIT, LATTICE_WORK_LIMIT);
        return 2;
    }
    return 0;
}

/* ---- what the run records -------------------------------------------------------- */

typedef struct record {
    FILE *csv;
    char csv_path[1024];
    int next_snap, frame, broken_total;
    double t_next_csv, t_next_vtk, worst, worst_mass, mach_max, fmax, cenv_max, ibb_made;
    double t_dem, t_diff, t_couple, tm[2]; /* the cost split; tm: plates and map, lbm_step */
    snapshot snap[N_SNAP];
    double vtk_t[MAX_FRAMES];
} record;

static void record_free(record *rec) {
    int k;
    for (k = 0; k < N_SNAP; ++k) { free(rec->snap[k].x); free(rec->snap[k].y); free(rec->snap[k].speed); free(rec->snap[k].broken); }
}

/* Allocates the snapshots and opens the CSV with its header (a resumed run:
   crush_ckpt_load opens it). 0, or 1 after a message. */
static int record_open(record *rec, const options *o, const scene *sc, const fluid *fl, int resumed) {
    int k, fail = 0;
    memset(rec, 0, sizeof *rec);
    for (k = 0; k < N_SNAP; ++k) {
        rec->snap[k].x = xcalloc((size_t)sc->np, sizeof(double), &fail);
        rec->snap[k].y = xcalloc((size_t)sc->np, sizeof(double), &fail);
        rec->snap[k].speed = xcalloc(lbm_cells(fl->nx, fl->ny), sizeof(double), &fail);
        rec->snap[k].broken = xcalloc((size_t)sc->nl, 1, &fail);
        rec->snap[k].t = -1;
    }
    if (fail) { fprintf(stderr, "crush_fluid: out of memory\n"); return 1; }
    if (resumed) return snprintf(rec->csv_path, sizeof rec->csv_path, "%s/crush_fluid_gas.csv", o->r.out) < 0;
    if (!(rec->csv = sup_open_out(o->r.out, "crush_fluid_gas.csv", rec->csv_path, sizeof rec->csv_path))) return 1;
    fprintf(rec->csv, "t,in_particles,in_fluid,outflow,broken_bonds,max_speed\n");
    return 0;
}

/* The snapshot due at time t (ts its nominal time), with its line on stderr. */
static void snapshot_take(snapshot *s, double ts, double t, double dt, const scene *sc, const fluid *fl, int broken) {
    size_t c, ncell = lbm_cells(fl->nx, fl->ny);
    double vd = 0, vo = 0;
    lbm_stats ls;
    int i;
    s->t = fabs(t - ts) <= dt ? ts : t;
    s->y_lo = sc->wpy[0]; s->y_hi = sc->wpy[1];
    memcpy(s->x, sc->x, sizeof(double) * (size_t)sc->np);
    memcpy(s->y, sc->y, sizeof(double) * (size_t)sc->np);
    memcpy(s->broken, sc->broken, (size_t)sc->nl);
    fluid_fields(fl, s->speed, NULL);
    lbm_get_stats(&fl->g, &ls);
    for (i = 0; i < sc->np; ++i) {
        double v = sqrt(sc->vx[i] * sc->vx[i] + sc->vy[i] * sc->vy[i]);
        if (v > vd) vd = v;
    }
    for (c = 0; c < ncell; ++c) /* gas clear of the disks */
        if (fl->type[c] == LBM_FLUID && s->speed[c] > vo) vo = s->speed[c];
    fprintf(stderr, "crush_fluid: t = %g, %d bonds broken, in particles %.4f, in fluid %.4f, out %.4f "
            "(of the initial), max |u| %.4g (Mach %.3g; in cells no disk covers %.4g), fastest disk "
            "%.4g, rho %.5f..%.5f\n", s->t, broken, scene_held(&sc->d) / sc->held0,
            fluid_gas(fl) / sc->held0, fluid_out(fl) / sc->held0, ls.u_max * fl->dx / fl->dt, ls.mach,
            vo, vd, ls.rho_min, ls.rho_max);
}

/* The outputs at the present state (step, time t): a CSV row with the budget
   check, a VTK frame, the snapshots due. Returns failures. */
static int record_state(record *rec, const options *o, const scene *sc, const fluid *fl, long step, int last) {
    double dt = o->r.dt, t = step * dt;
    int failures = 0;
    if (t >= rec->t_next_csv - 1e-9 * dt || last) {
        double held = scene_held(&sc->d), inf = fluid_gas(fl), out = fluid_out(fl), e, e2;
        if (fl->ibb) { /* the coal gas the interpolated walls made or lost, counted */
            double made = fluid_ibb_gas(fl);
            e = fabs(held + inf + out - made - sc->held0) / sc->held0;
            e2 = fabs(held + fluid_gas_lbm_mass(fl) + out - made - sc->held0) / sc->held0;
            if (fabs(made) > rec->ibb_made) rec->ibb_made = fabs(made);
        } else {
            e = fabs(held + inf + out - sc->held0) / sc->held0;
            e2 = fabs(held + fluid_gas_lbm_mass(fl) + out - sc->held0) / sc->held0;
        }
        lbm_stats ls;
        lbm_get_stats(&fl->g, &ls);
        if (ls.mach > rec->mach_max) rec->mach_max = ls.mach;
        if (e > rec->worst) rec->worst = e;
        if (e2 > rec->worst_mass) rec->worst_mass = e2;
        fprintf(rec->csv, "%.6g,%.17g,%.17g,%.17g,%d,%.10g\n", t, held, inf, out, rec->broken_total,
                ls.u_max * fl->dx / fl->dt);
        rec->t_next_csv += o->r.csv_every;
    }
    if ((t >= rec->t_next_vtk - 1e-9 * dt || last) && rec->frame < MAX_FRAMES) {
        rec->vtk_t[rec->frame] = t;
        failures += o->r.vtk_legacy ? write_vtk(o->r.out, rec->frame, sc, fl, t)
                                    : write_vtk_xml(o->r.out, rec->frame, sc, fl, t);
        rec->frame++;
        rec->t_next_vtk += o->r.vtk_every;
    }
    while (rec->next_snap < N_SNAP && (t >= snap_t[rec->next_snap] - 0.5 * dt || last)) {
        snapshot_take(&rec->snap[rec->next_snap], snap_t[rec->next_snap], t, dt, sc, fl, rec->broken_total);
        rec->next_snap++;
    }
    return failures;
}

/* ---- the run ----------------------------------------------------------------------- */

/* One mechanical step (ORDER OF ONE STEP above), timed into rec. 0, or a status after a message. */
static int one_step(scene *sc, fluid *fl, const options *o, record *rec, long step, double t) {
    double ta = sup_now(), tb;
    int st, k, i;
    memset(fl->rel, 0, sizeof(double) * (size_t)sc->np);
    if ((st = cd_advance(&sc->d, CD_EULER, o->r.dt)) != CD_OK) {
        fprintf(stderr, "crush_fluid: diffusion at t = %g: %s\n", t, cd_status_message(st));
        return st;
    }
    tb = sup_now();
    rec->t_diff += tb - ta;
    if ((st = fluid_sources(fl, sc)) != LBM_OK) {
        fprintf(stderr, "crush_fluid: sources at t = %g: %s\n", t, lbm_status_message(st));
        return st;
    }
    /* the fluid force and torque enter dem_step as the disks' external forces
       (sc->s.p.fx_ext = fl->ffx, ...: set once, the arrays are refreshed each step) */
    ta = sup_now();
    rec->t_couple += ta - tb;
    if ((st = dem_step(&sc->s, o->r.dt)) != DEM_OK) {
        fprintf(stderr, "crush_fluid: step %ld (t = %g): %s\n", step, t, dem_status_message(st));
        return st;
    }
    k = break_bonds(sc, &o->r.p);
    tb = sup_now();
    rec->t_dem += tb - ta;
    if (k < 0) return CD_ERR_INVALID_ARGUMENT;
    rec->broken_total += k;
    ta = sup_now();
    rec->t_diff += ta - tb;
    if ((step + 1) % o->lbm_every == 0) {
        if ((st = fluid_step(fl, sc, rec->tm)) != LBM_OK) {
            fprintf(stderr, "crush_fluid: lattice step at t = %g: %s\n", t, lbm_status_message(st));
            return st;
        }
        for (i = 0; i < sc->np; ++i) {
            double f = sqrt(fl->ffx[i] * fl->ffx[i] + fl->ffy[i] * fl->ffy[i]);
            if (f > rec->fmax) rec->fmax = f;
        }
    }
    ta = sup_now();
    if ((st = fluid_cenv(fl, sc)) != LBM_OK) {
        fprintf(stderr, "crush_fluid: c_env at t = %g: %s\n", t, lbm_status_message(st));
        return st;
    }
    for (i = 0; i < sc->np; ++i) if (sc->cenv[i] > rec->cenv_max) rec->cenv_max = sc->cenv[i];
    rec->t_couple += sup_now() - ta;
    return 0;
}

/* Everything a checkpoint holds (crush_restart.h): the scene's parts, the gas's and the record's. */
typedef struct ckpt_state {
    crush_ckpt_part part[CRUSH_CKPT_MAX_PARTS];
    int n;
    int ints[3];
    long long lsteps[2];     /* g.steps, the layout's parity */
    double reals[8], scal[8], gas[15], snap_reals[N_SNAP][3];
    lbm_real *pops;          /* every cell's nine populations */
    char opts[4096];
} ckpt_state;

static int ckpt_parts(ckpt_state *cs, const options *o, scene *sc, fluid *fl, record *rec) {
    static const char *snap_names[N_SNAP][5] = {
        {"rec.snap0.t", "rec.snap0.x", "rec.snap0.y", "rec.snap0.speed", "rec.snap0.broken"},
        {"rec.snap1.t", "rec.snap1.x", "rec.snap1.y", "rec.snap1.speed", "rec.snap1.broken"},
        {"rec.snap2.t", "rec.snap2.x", "rec.snap2.y", "rec.snap2.speed", "rec.snap2.broken"}};
    size_t np = (size_t)sc->np, nc = lbm_cells(fl->nx, fl->ny), D = sizeof(double), L = sizeof(lbm_real);
    int k, len;
    cs->n = 0;
    len = crush_ckpt_run_text(cs->opts, sizeof cs->opts, &o->r);
    snprintf(cs->opts + len, sizeof cs->opts - (size_t)len,
             "cell = %.17g\nmargin = %.17g\nnu = %.17g\nrho_scale = %.17g\nrho_gas = %.17g\nlbm_every = %d\n"
             "fluid_boundary = %s\n",
             o->cell, o->margin, o->nu, o->rho_scale, o->rho_gas, o->lbm_every, o->ibb ? "ibb" : "psm");
    if (!(cs->pops = malloc(9 * L * nc))) return 1;
    crush_ckpt_scene_parts(sc, cs->part, &cs->n, cs->scal);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.populations", cs->pops, 9 * L * nc);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.steps", cs->lsteps, sizeof cs->lsteps);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.budgets", cs->gas, sizeof cs->gas);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.type", fl->type, nc);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.psm_frac", fl->frac, L * nc);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.psm_owner", fl->owner, sizeof(int) * nc);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.x", fl->X, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.y", fl->Y, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.r", fl->R, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.vx", fl->VX, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.vy", fl->VY, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.omega", fl->OM, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.fx", fl->FX, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.fy", fl->FY, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "lbm.disk.torque", fl->TQ, L * np);
    crush_ckpt_part_add(cs->part, &cs->n, "gas.force.x", fl->ffx, D * np);
    crush_ckpt_part_add(cs->part, &cs->n, "gas.force.y", fl->ffy, D * np);
    crush_ckpt_part_add(cs->part, &cs->n, "gas.torque", fl->ftq, D * np);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.ints", cs->ints, sizeof cs->ints);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.reals", cs->reals, sizeof cs->reals);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.vtk_t", rec->vtk_t, sizeof rec->vtk_t);
    for (k = 0; k < N_SNAP; ++k) {
        crush_ckpt_part_add(cs->part, &cs->n, snap_names[k][0], cs->snap_reals[k], sizeof cs->snap_reals[k]);
        crush_ckpt_part_add(cs->part, &cs->n, snap_names[k][1], rec->snap[k].x, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, snap_names[k][2], rec->snap[k].y, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, snap_names[k][3], rec->snap[k].speed, D * nc);
        crush_ckpt_part_add(cs->part, &cs->n, snap_names[k][4], rec->snap[k].broken, (size_t)sc->nl);
    }
    return 0;
}

/* The gas's and the record's scalars and the populations into (save = 1) or out of
   (save = 0) the checkpoint's copies; restoring lays the populations out again
   (lbm_set_parity, lbm_set_populations). An lbm status. */
static int ckpt_scalars(ckpt_state *cs, fluid *fl, record *rec, int save) {
    int *iv[3], k, st = LBM_OK, odd = 0;
    double *rv[8], *gv[15];
    long c, nc = (long)lbm_cells(fl->nx, fl->ny);
    iv[0] = &rec->next_snap; iv[1] = &rec->frame; iv[2] = &rec->broken_total;
    rv[0] = &rec->t_next_csv; rv[1] = &rec->t_next_vtk; rv[2] = &rec->worst; rv[3] = &rec->worst_mass;
    rv[4] = &rec->mach_max; rv[5] = &rec->fmax; rv[6] = &rec->cenv_max; rv[7] = &rec->ibb_made;
    gv[0] = &fl->g.outflow[0]; gv[1] = &fl->g.outflow[1]; gv[2] = &fl->g.outflow_y[0]; gv[3] = &fl->g.outflow_y[1];
    gv[4] = &fl->g.added; gv[5] = &fl->g.removed; gv[6] = &fl->g.wall_force[0]; gv[7] = &fl->g.wall_force[1];
    gv[8] = &fl->m0; gv[9] = &fl->e0; gv[10] = &fl->ambient_removed; gv[11] = &fl->injected;
    gv[12] = &fl->g.ibb_mass; gv[13] = &fl->ibb0; gv[14] = &fl->nf0;
    for (k = 0; k < 3; ++k) { if (save) cs->ints[k] = *iv[k]; else *iv[k] = cs->ints[k]; }
    for (k = 0; k < 8; ++k) { if (save) cs->reals[k] = *rv[k]; else *rv[k] = cs->reals[k]; }
    for (k = 0; k < 15; ++k) { if (save) cs->gas[k] = *gv[k]; else *gv[k] = cs->gas[k]; }
    for (k = 0; k < N_SNAP; ++k) {
        snapshot *sn = &rec->snap[k];
        if (save) { cs->snap_reals[k][0] = sn->t; cs->snap_reals[k][1] = sn->y_lo; cs->snap_reals[k][2] = sn->y_hi; }
        else { sn->t = cs->snap_reals[k][0]; sn->y_lo = cs->snap_reals[k][1]; sn->y_hi = cs->snap_reals[k][2]; }
    }
    if (save) {
        cs->lsteps[0] = fl->g.steps;
        st = lbm_get_parity(&fl->g, &odd);
        cs->lsteps[1] = odd;
        for (c = 0; st == LBM_OK && c < nc; ++c) st = lbm_populations(&fl->g, c, cs->pops + 9 * c);
        return st;
    }
    fl->g.steps = (long)cs->lsteps[0];
    memset(fl->track, 0, fl->track_bytes); /* type, frac, owner restored: the next map in full */
    memset(fl->hood, 0, fl->hood_bytes);   /* and the next release walks the neighbourhoods */
    st = lbm_set_parity(&fl->g, (int)cs->lsteps[1]);
    for (c = 0; st == LBM_OK && c < nc; ++c) st = lbm_set_populations(&fl->g, c, cs->pops + 9 * c);
    return st;
}

/* The run: outputs, then one step, to t_end, from step *steps (0, or a resumed
   run's step, whose outputs are written already); a checkpoint where one is due
   (crush_restart.h). *steps: the steps done; *stopped: 1 when the run stopped (-1: a stopping checkpoint failed) at
   a checkpoint. Returns failures. */
static int run_fluid(scene *sc, fluid *fl, const options *o, record *rec, long *steps, crush_ckpt *ck,
                     ckpt_state *cs, int *stopped) {
    sup_progress prog;
    long step, start = *steps;
    int st = LBM_OK, failures = 0, stop = 0;
    sup_progress_start(&prog, "crush_fluid", (double)o->r.n_steps);
    if (start == 0) st = fluid_cenv(fl, sc); /* a resumed run has the saved c_env */
    if (st != LBM_OK) fprintf(stderr, "crush_fluid: c_env: %s\n", lbm_status_message(st));
    for (step = start; st == LBM_OK; ++step) {
        int last = step >= o->r.n_steps;
        double t = step * o->r.dt;
        if (step > start || start == 0) failures += record_state(rec, o, sc, fl, step, last);
        if (last) break;
        if (step > start && crush_ckpt_due(ck, t, o->r.dt, &stop)) {
            crush_ckpt_scene_scalars(sc, cs->scal);
            if (ckpt_scalars(cs, fl, rec, 1) != LBM_OK ||
                crush_ckpt_save(ck, "crush_fluid", cs->opts, cs->part, cs->n, rec->csv, rec->csv_path, step, t, &sc->s)) {
                failures++; /* a periodic one: the run goes on, and fails at the end */
                if (stop) { /* a stopping one: the run stops, with no checkpoint to resume from */
                    *stopped = -1;
                    break;
                }
            } else if (stop) {
                *stopped = 1;
                break;
            }
        }
        if ((st = one_step(sc, fl, o, rec, step, step * o->r.dt)) != 0) break;
        if (step % 64 == 0) sup_progress_update(&prog, (double)step);
    }
    sup_progress_end(&prog);
    *steps = step;
    return failures + (st != 0);
}

/* ---- what it prints ------------------------------------------------------------------ */

static void print_setup(const options *o, const scene *sc, const fluid *fl) {
    printf("crush_fluid: %d disks, %d bonds, width %g, height %.4f; plates at %g each; dt_mech %.5g, %ld steps\n",
           sc->np, sc->nl, sc->width, sc->h0, o->r.p.speed, o->r.dt, o->r.n_steps);
    printf("crush_fluid: lattice %d x %d cells of dx = %g m (disk radius %g cells), x in [%g, %g], "
           "lattice dt = %d dt_mech = %.5g\n", fl->nx, fl->ny, fl->dx, 1 / fl->dx, fl->xlo, fl->xlo + (fl->nx - 1) * fl->dx,
           o->lbm_every, fl->dt);
    printf("crush_fluid: nu %g m^2/s -> tau %.4f (lbm_tau_from_nu; TRT, Lambda 1/4); sound speed %.4g m/s; "
           "velocity unit dx/dt %.4g m/s\n", o->nu, (double)fl->g.tau, sqrt(LBM_CS2) * fl->dx / fl->dt, fl->dx / fl->dt);
    printf("crush_fluid: c_env = (rho - 1) / %g; amount -> lattice mass x %g (rho_scale / dx^2); "
           "gas density %g: force unit %.4g N, torque unit %.4g N m\n", fl->rho_scale,
           fl->rho_scale / (fl->dx * fl->dx), fl->rho_gas, fl->fu, fl->tu);
    printf("crush_fluid: left and right edges LBM_EDGE_PRESSURE at rho = 1; plates: LBM_SOLID rows stepping with "
           "the DEM plates; exposure %s\n", o->r.exposure);
    if (fl->ibb) printf("crush_fluid: disks: interpolated bounce-back (lbm_ibb_map, linear; %ld links at t = 0), not PSM\n",
                        fl->b.n);
}

/* The summary on stdout (with the cost split as bench lines) and the budget and Mach checks. Returns failures. */
static int print_result(const options *o, const scene *sc, const fluid *fl, const record *rec, long steps,
                        double seconds) {
    double all = rec->t_dem + rec->t_diff + rec->t_couple + rec->tm[0] + rec->tm[1], conv = fl->dx * fl->dx / fl->rho_scale;
    int failures = 0;
    printf("crush_fluid: %ld mechanical and %ld lattice steps in %.2f s; %d of %d bonds broken (%.1f%%)\n", steps,
           fl->g.steps, seconds, rec->broken_total, sc->nl, 100.0 * rec->broken_total / sc->nl);
    printf("crush_fluid: cost: DEM %.1f s, diffusion %.2f s, coupling %.1f s (sources, c_env, fluid force: %.1f s; "
           "plate rows and %s: %.1f s), fluid (lbm_step) %.1f s\n", rec->t_dem, rec->t_diff,
           rec->t_couple + rec->tm[0], rec->t_couple, fl->ibb ? "lbm_ibb_map" : "lbm_psm_update", rec->tm[0], rec->tm[1]);
    /* the same split as bench lines (make bench runs a short crush_fluid for them) */
    printf("bench: crush_fluid_cost_dem %.3f s %.1f%%\n", rec->t_dem, 100 * rec->t_dem / all);
    printf("bench: crush_fluid_cost_diffusion %.3f s %.1f%%\n", rec->t_diff, 100 * rec->t_diff / all);
    printf("bench: crush_fluid_cost_coupling %.3f s %.1f%%\n", rec->t_couple + rec->tm[0],
           100 * (rec->t_couple + rec->tm[0]) / all);
    printf("bench: crush_fluid_cost_fluid %.3f s %.1f%%\n", rec->tm[1], 100 * rec->tm[1] / all);
    printf("crush_fluid: at t = %g: in particles %.4f, in the gas %.4f, out through the edges %.4f "
           "(left %.4f, right %.4f) of the initial amount\n", steps * o->r.dt, scene_held(&sc->d) / sc->held0,
           fluid_gas(fl) / sc->held0, fluid_out(fl) / sc->held0, fl->g.outflow[0] * conv / sc->held0,
           fl->g.outflow[1] * conv / sc->held0);
    printf("crush_fluid: tau %.4f, highest Mach number at the output times %.3g (keep < 0.1); highest c_env %.4g; "
           "largest fluid force on a disk %.3g N\n", (double)fl->g.tau, rec->mach_max, rec->cenv_max, rec->fmax);
    printf("crush_fluid: worst |in particles + in fluid + outflow - initial| / initial at the output times: %.2e "
           "(in fluid from lbm_get_stats' mass - initial mass: %.2e)\n", rec->worst, rec->worst_mass);
    if (fl->ibb)
        printf("crush_fluid: coal gas the interpolated walls made (+) or lost (-), counted in the budget above: %.3e "
               "at the end, at most %.3e at the output times (of the initial amount); the disks' cells: %.0f fluid cells "
               "at t = 0, %.0f at the end\n", fluid_ibb_gas(fl) / sc->held0, rec->ibb_made / sc->held0, fl->nf0,
               fluid_cells(fl));
    if (rec->worst > 1e-10) { fprintf(stderr, "crush_fluid: the amount budget is off by more than 1e-10\n"); failures++; }
    if (rec->mach_max >= 0.1) { fprintf(stderr, "crush_fluid: Mach number %.3g >= 0.1\n", rec->mach_max); failures++; }
    return failures;
}

/* ---- main ------------------------------------------------------------------------ */

static options default_options(void) {
    options o;
    memset(&o, 0, sizeof o);
    o.r = crush_default_run("crush_fluid");
    o.cell = 0.5; o.margin = 10; o.lbm_every = 1; o.nu = 24; o.rho_scale = 0.1; o.rho_gas = 1e-3; o.boundary = "psm";
    return o;
}

int main(int argc, char **argv) {
    options o = default_options();
    crush_ckpt ck = crush_ckpt_default();
    static ckpt_state cs;
    sup_option opts[] = {
        CRUSH_RUN_OPTIONS(o.r),
        CRUSH_CKPT_OPTIONS(ck),
        {"--cell", SUP_OPT_DOUBLE, &o.cell, NULL, 0, "lattice cell size (m = disk radii)", SUP_MIN | SUP_MAX, 0.2, 1},
        {"--margin", SUP_OPT_DOUBLE, &o.margin, NULL, 0, "gas between the sample's free sides and the pressure edges (m)",
         SUP_MIN | SUP_MAX, 2, 1000},
        {"--lbm-every", SUP_OPT_INT, &o.lbm_every, NULL, 0, "mechanical steps per lattice step (lattice dt = this x dt_mech)",
         SUP_MIN | SUP_MAX, 1, 1000},
        {"--nu", SUP_OPT_DOUBLE, &o.nu, NULL, 0, "gas kinematic viscosity (m^2/s; sets tau)", SUP_MIN_OPEN | SUP_MAX, 0, 1e6},
        {"--rho-scale", SUP_OPT_DOUBLE, &o.rho_scale, NULL, 0,
         "lattice density excess per unit concentration: c_env = (rho - 1) / rho_scale (m^2 per amount)",
         SUP_MIN_OPEN | SUP_MAX, 0, 1e3},
        {"--rho-gas", SUP_OPT_DOUBLE, &o.rho_gas, NULL, 0,
         "gas density at lattice rho = 1 over the disks' density (scales the fluid force; dimensionless)",
         SUP_MIN | SUP_MAX, 0, 1e3},
        {"--force", SUP_OPT_FLAG, &o.r.force, NULL, 0, "run even when the work is above 1e9 disk steps, the lattice "
         "above 4e6 cells or 5e9 cell updates", SUP_RANGE_NONE, 0, 0},
        {"--fluid-boundary", SUP_OPT_STRING, &o.boundary, NULL, 0, "the disks' boundary in the gas: psm (partially "
         "saturated cells) or ibb (interpolated bounce-back, linear)", SUP_RANGE_NONE, 0, 0},
    };
    scene sc;
    fluid fl;
    record rec;
    long steps = 0;
    double t0;
    int st, failures, stopped = 0;

    st = sup_parse(argc, argv, "crush_fluid",
                   "The crushed coal sample of crush.c inside a D2Q9 lattice Boltzmann gas, coupled both ways "
                   "(paper Fig. 7).",
                   opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? crush_close_stdout("crush_fluid") : 2;
    if (strcmp(o.boundary, "psm") && strcmp(o.boundary, "ibb")) {
        fprintf(stderr, "crush_fluid: --fluid-boundary must be psm or ibb, not '%s'\n", o.boundary);
        return 2;
    }
    o.ibb = !strcmp(o.boundary, "ibb");
    if ((st = crush_start(&o.r, &sc, 1)) != 0) return st == CRUSH_DONE ? 0 : st;
    if ((st = fluid_check(&o, &sc)) != 0) { scene_free(&sc); return st; }
    if ((st = dem_prepare(&sc.s)) != DEM_OK) {
        fprintf(stderr, "crush_fluid: %s\n", dem_status_message(st));
        scene_free(&sc);
        return 1;
    }
    if ((st = fluid_build(&fl, &sc, &o, o.r.dt)) != LBM_OK) {
        fprintf(stderr, "crush_fluid: %s\n", lbm_status_message(st));
        fluid_free(&fl); scene_free(&sc);
        return 1;
    }
    sc.s.p.fx_ext = fl.ffx; sc.s.p.fy_ext = fl.ffy; sc.s.p.torque_ext = fl.ftq; /* the gas drags the disks */
    sc.d.p.released_each = fl.rel; /* and takes what each particle releases */
    memset(&rec, 0, sizeof rec);
    if ((st = crush_ckpt_setup(&ck, "crush_fluid", o.r.out)) != 0 || sup_mkdir_p(o.r.out) ||
        record_open(&rec, &o, &sc, &fl, ck.restart != NULL) || ckpt_parts(&cs, &o, &sc, &fl, &rec)) {
        record_free(&rec); fluid_free(&fl); scene_free(&sc);
        return st ? st : 1;
    }
    if (ck.restart) {
        st = crush_ckpt_load(&ck, "crush_fluid", cs.opts, cs.part, cs.n, &rec.csv, rec.csv_path, &steps, &sc, cs.scal);
        if (st == 0 && (st = ckpt_scalars(&cs, &fl, &rec, 0)) != LBM_OK)
            fprintf(stderr, "crush_fluid: option --restart: the gas state: %s\n", lbm_status_message(st));
        if (st) {
            if (rec.csv) fclose(rec.csv);
            record_free(&rec); fluid_free(&fl); scene_free(&sc); free(cs.pops);
            return 1;
        }
    }
    print_setup(&o, &sc, &fl);

    t0 = sup_now();
    failures = run_fluid(&sc, &fl, &o, &rec, &steps, &ck, &cs, &stopped);
    failures += crush_close("crush_fluid", rec.csv, rec.csv_path);
    free(cs.pops);
    if (stopped) { /* no figures for a run that stopped part way */
        record_free(&rec); fluid_free(&fl); scene_free(&sc);
        if (stopped < 0) {
            fprintf(stderr, "crush_fluid: stopped at t = %.6g, but the checkpoint %s could not be written: "
                            "the outputs end there and cannot be resumed\n", steps * o.r.dt, ck.path);
            crush_close_stdout("crush_fluid");
            return 1;
        }
        if (crush_close_stdout("crush_fluid")) return 1;
        st = crush_ckpt_stopped(&ck, "crush_fluid", steps * o.r.dt);
        return failures ? 1 : st; /* 1 after an earlier periodic checkpoint failed */
    }
    failures += print_result(&o, &sc, &fl, &rec, steps, sup_now() - t0);
    for (st = 0; st < N_SNAP && rec.snap[st].t >= 0; ++st) {}
    failures += write_fig7(o.r.out, &sc, &fl, rec.snap, st);
    if (o.r.vtk_legacy)
        printf("crush_fluid: wrote %s/{crush_fluid_gas.csv, fig7_velocity.png, crush_fluid_grid_0000..%04d.vtk, "
               "crush_fluid_particles_0000..%04d.vtk}\n", o.r.out, rec.frame - 1, rec.frame - 1);
    else {
        failures += write_pvd(o.r.out, rec.frame, rec.vtk_t);
        printf("crush_fluid: wrote %s/{crush_fluid_gas.csv, fig7_velocity.png, crush_fluid_grid_0000..%04d.vti, "
               "crush_fluid_{particles,bonds}_0000..%04d.vtu, crush_fluid.pvd}\n", o.r.out, rec.frame - 1,
               rec.frame - 1);
    }

    record_free(&rec);
    fluid_free(&fl);
    scene_free(&sc);
    failures += crush_close_stdout("crush_fluid");
    return failures ? 1 : 0;
}
