/* crush3d_fluid.c - the bonded 3D core of examples/crush3d.c crushed between
   its platens inside a D3Q19 lattice Boltzmann gas, coupled both ways as
   examples/crush_fluid.c couples the 2D sample to D2Q9.

   THE CORE: crush3d's (examples/crush3d_scene.h, built by the same code:
   the random dense packing cut to a cylinder 1 : 2, a Wang et al. bond on
   every Laguerre face, the platens on its flat ends, the diffusion along
   the intact bonds and the desorption through every open face), with the
   same options and defaults except the size: --n 500 (492 spheres, 11.2 m
   across and 22.8 m tall) and --t-end 3.5 (platen strain 1.5%, past the
   peak), so that the gas around it runs in a few minutes (a 998-sphere
   core, --n 1000 --t-end 4, takes about four times as long). What changes:
   the environment of the exposed spheres is not a perfect sink (c = 0) but
   the gas of the lattice, and the gas pushes on the spheres.

   THE GAS BOX: cubic cells of dx = --cell (0.5 m: a sphere of radius 0.5
   to 1 m is 1 to 2 cells in radius), x and y from the core's outline minus
   --margin (3 m) to plus it, z between the platens; cell (i, j, k) has its
   centre at lo + (i, j, k) dx, with cell layer 0 half a cell below the
   lower platen (its half-way wall is the platen). The four side faces are
   LBM_FACE_OUTFLOW (open, what leaves counted in g.outflow[0..3]); the
   platens are layers of LBM_SOLID cells that follow the DEM platens: a
   cell whose centre lies beyond a platen is solid, and when a platen
   covers a cell lbm_cover_cell3d turns it solid and hands its excess rho -
   rho0 (its coal gas) to the cell next to it inward and its rho0 (ambient
   gas in the platen's volume) out of the fluid, so the moving platens make
   or lose no coal gas. The z faces are walls (behind the platen layers).

   UNITS (SI as crush3d; lbm.h's helpers): lattice dt = --lbm-every x the
   mechanical dt (default 3: 1.67e-3 s); nu = --nu (24 m^2/s) -> tau =
   lbm_tau_from_nu(nu, dx, dt) (TRT, Lambda 1/4). A lattice mass unit is
   rho_gas dx^3 of DEM mass, rho_gas = --rho-gas (1e-3) of the spheres'
   density, so a lattice force is rho_gas dx^4 / dt^2 and a lattice torque
   that times dx. The sphere velocities and spins go to lbm_spheres3d in
   lattice units.

   THE COUPLING, BOTH WAYS (as crush_fluid.c):
   - c_env = (rho - rho0) / rho_scale, rho_scale = --rho-scale (0.1), and an
     amount N of gas (m^3 of cell volume x concentration) is N rho_scale /
     dx^3 of lattice mass. Every mechanical step the gas each exposed sphere
     released (coaldiff.h's p.released_each) enters the fluid-like cells
     whose centres lie within r + 1 cell of its centre, in proportion to
     their uncovered fractions 1 - eps (lbm_release3d), and c_env of each
     exposed sphere is the weighted mean of (rho - rho0) / rho_scale there
     (lbm_sample3d): where gas accumulates, the sphere desorbs more slowly.
   - All spheres are partially saturated cells (lbm_psm_map3d before every
     lattice step); lbm_step3d returns each sphere's force and torque,
     which, in DEM units, are dem.h's external forces and torques (fx_ext ..
     tz_ext) over the next mechanical steps.
   - Covered and uncovered cells: a sphere's cells stay fluid-like (PSM
     cells, even those it covers whole, keep their gas and move it with the
     solid), so spheres hand on no mass; the platens cover cells and hand
     their gas on through lbm_cover_cell3d (above).
   ORDER OF ONE STEP: cd_advance (Euler; each sphere's release in
   released_each) -> those releases into the fluid -> dem_step3d (the
   fluid's force and torque as external ones) -> broken bonds
   (cd_open_links) -> every --lbm-every steps: platen layers,
   lbm_psm_map3d, lbm_step3d -> c_env from the fluid.

   CONSERVATION (every CSV row, and the run fails when worse than 1e-12 of
   the initial amount): held (cd_get_stats) + fluid + outflow = initial,
   fluid = (sum over fluid-like cells of rho - rho0, minus its value at
   t = 0) dx^3 / rho_scale, outflow = sum of g.outflow dx^3 / rho_scale;
   and released = fluid + outflow.

   OUTPUTS (in --out, default out/)
     crush3d_fluid_gas.csv  t,held,fluid,outflow,released,initial,broken_bonds,
                            platen_force,platen_gap,max_speed (amounts in
                            m^3 x concentration; platen_force N, the mean of
                            the two platens'; gap m; max_speed the highest
                            gas |u|, m/s)
     crush3d_fluid_slice.png  the gas speed in the cell layer through the
                            core's axis (y = axis) at t_end/3, 2 t_end/3,
                            t_end, the circles where that plane cuts the
                            spheres drawn over it, platens grey
     crush3d_fluid_grid_NNNN.vti, crush3d_fluid_particles_NNNN.vtu,
     crush3d_fluid_bonds_NNNN.vtu, crush3d_fluid.pvd  every --vtk-every: the
                            lattice as ImageData cells (density, velocity
                            m/s, speed, solid_fraction, cell_type), the
                            spheres as crush3d writes them (plus c_env,
                            fluid_force, fluid_torque) and the bonds
   The cost split (DEM, diffusion, coupling, fluid) at the end, also as
   bench: lines. Run with --help for the options. */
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
#include "support/geometry.h"
#include "support/png.h"
#include "support/progress.h"
#include "support/vtk.h"

#define PI 3.14159265358979323846
#define N_SNAP 3
#define MAX_FRAMES 1001
#define REACH 1 /* a sphere's gas neighbourhood: cells within its radius + REACH cells */
#define C3F_WORK_LIMIT 2e9
#define C3F_CELLS_LIMIT 2e7
#define C3F_UPDATES_LIMIT 2e10

#include "crush3d_scene.h"
#include "crush3d_run.h"

typedef struct opts3f {
    c3_params p;
    double t_end, dt_frac, csv_every, vtk_every;
    double cell, margin, nu, rho_scale, rho_gas;
    int lbm_every, force;
    const char *out;
    long n_steps, csv_steps, vtk_steps;
    double dt, wave;
} opts3f;

/* ---- the gas: D3Q19 (lbm.h's 3D section) ---------------------------------------- */

typedef struct gas3d {
    int nx, ny, nz;
    double dx, dt, lo[3];       /* cell size, lattice step; centre of cell (0, 0, 0) */
    double rho0, rho_scale, conv; /* conv: amount -> lattice mass, rho_scale / dx^3 */
    double fu, tu;              /* DEM force and torque per lattice unit */
    unsigned char *type;
    lbm_real *frac;
    int *owner;
    lbm_grid3d g;
    lbm_spheres3d s;
    lbm_real *X, *Y, *Z, *R, *VX, *VY, *VZ, *WX, *WY, *WZ, *FX, *FY, *FZ, *TX, *TY, *TZ;
    double *ffx, *ffy, *ffz, *ftx, *fty, *ftz; /* fluid force and torque on each sphere, DEM units */
    double *rel;                /* each sphere's release in the last diffusion step */
    lbm_real *amount;           /* the same as lattice mass, for lbm_release3d */
    unsigned char *active;      /* exposed spheres, whose c_env lbm_sample3d reads */
    lbm_real *excess;
    long *cell;                 /* lbm_release3d's source list */
    lbm_real *dm;
    size_t cap;
    double e0;                  /* fluid excess at t = 0 */
} gas3d;

static void *xalloc(size_t n, size_t size, int *fail) { return c3_alloc(n, size, fail); }

static size_t gas_cells(const gas3d *gs) { return lbm_cells3d(gs->nx, gs->ny, gs->nz); }

/* the lattice's size from the core (before anything is allocated) */
static void gas_size(const opts3f *o, const c3_scene *sc, int *nx, int *ny, int *nz) {
    double w = 2 * (sc->radius + o->margin);
    *nx = *ny = (int)ceil(w / o->cell) + 1;
    *nz = (int)ceil(sc->h0 / o->cell) + 2;
}

/* density of cell c from its populations (lbm_populations3d), in double */
static double cell_rho(const gas3d *gs, size_t c) {
    lbm_real f[19];
    double r = 0;
    int i;
    lbm_populations3d(&gs->g, (long)c, f);
    for (i = 0; i < 19; ++i) r += (double)f[i];
    return r;
}

/* sum over fluid-like cells of rho - rho0 (the background taken off cell by cell) */
static double gas_excess(const gas3d *gs) {
    size_t n = gas_cells(gs), c;
    double e = 0;
    for (c = 0; c < n; ++c)
        if (gs->type[c] != LBM_SOLID) e += cell_rho(gs, c) - gs->rho0;
    return e;
}
static double gas_fluid(const gas3d *gs) { return (gas_excess(gs) - gs->e0) / gs->conv; }
static double gas_out(const gas3d *gs) {
    double s = 0;
    int k;
    for (k = 0; k < 6; ++k) s += gs->g.outflow[k];
    return s / gs->conv;
}

/* The spheres in lattice units from the DEM state, then the partially saturated map. */
static int gas_map(gas3d *gs, const c3_scene *sc) {
    int i;
    for (i = 0; i < sc->np; ++i) {
        gs->X[i] = (lbm_real)((sc->x[i] - gs->lo[0]) / gs->dx);
        gs->Y[i] = (lbm_real)((sc->y[i] - gs->lo[1]) / gs->dx);
        gs->Z[i] = (lbm_real)((sc->z[i] - gs->lo[2]) / gs->dx);
        gs->R[i] = (lbm_real)(sc->rad[i] / gs->dx);
        gs->VX[i] = (lbm_real)lbm_to_lattice_velocity(sc->vx[i], gs->dx, gs->dt);
        gs->VY[i] = (lbm_real)lbm_to_lattice_velocity(sc->vy[i], gs->dx, gs->dt);
        gs->VZ[i] = (lbm_real)lbm_to_lattice_velocity(sc->vz[i], gs->dx, gs->dt);
        gs->WX[i] = (lbm_real)(sc->wx[i] * gs->dt);
        gs->WY[i] = (lbm_real)(sc->wy[i] * gs->dt);
        gs->WZ[i] = (lbm_real)(sc->wz[i] * gs->dt);
    }
    return lbm_psm_map3d(&gs->g, &gs->s, gs->type, gs->frac, gs->owner);
}

/* Platen layers: cells whose centre lies beyond a platen are solid (layers 0 and
   nz - 1 always); a cell a platen covers hands its excess to the cell inward
   (lbm_cover_cell3d, drop rho0). An lbm status. */
static int gas_platens(gas3d *gs, double z_lo, double z_hi) {
    int i, j, k, st;
    for (k = 0; k < gs->nz; ++k) {
        double zc = gs->lo[2] + k * gs->dx;
        int solid = k == 0 || k == gs->nz - 1 || zc < z_lo || zc > z_hi, step = zc < 0.5 * (z_lo + z_hi) ? 1 : -1;
        if (!solid) continue;
        for (j = 0; j < gs->ny; ++j)
            for (i = 0; i < gs->nx; ++i) {
                long c = (long)i + (long)gs->nx * ((long)j + (long)gs->ny * k);
                long to = c + (long)step * gs->nx * gs->ny;
                if (gs->type[c] == LBM_SOLID) continue;
                if ((st = lbm_cover_cell3d(&gs->g, gs->type, c, to, (lbm_real)gs->rho0)) != LBM_OK) return st;
            }
    }
    return LBM_OK;
}

/* c_env of every exposed sphere from the gas next to it; 0 for the others. */
static int gas_cenv(gas3d *gs, c3_scene *sc) {
    int i, st;
    for (i = 0; i < sc->np; ++i) gs->active[i] = sc->role[i] == CD_EXPOSED;
    if ((st = lbm_sample3d(&gs->g, &gs->s, REACH, (lbm_real)gs->rho0, gs->active, gs->excess)) != LBM_OK) return st;
    for (i = 0; i < sc->np; ++i) sc->cenv[i] = (double)gs->excess[i] / gs->rho_scale;
    return LBM_OK;
}

/* the releases of the last diffusion step into the fluid around each sphere */
static int gas_sources(gas3d *gs, const c3_scene *sc) {
    int i;
    for (i = 0; i < sc->np; ++i)
        gs->amount[i] = (lbm_real)(sc->role[i] == CD_EXPOSED && sc->kenv[i] > 0 ? gs->rel[i] * gs->conv : 0);
    return lbm_release3d(&gs->g, &gs->s, REACH, gs->amount, gs->cell, gs->dm, gs->cap);
}

static void gas_free(gas3d *gs) {
    void *v[] = {gs->g.work, gs->type, gs->frac, gs->owner, gs->X, gs->Y, gs->Z, gs->R, gs->VX, gs->VY, gs->VZ,
                 gs->WX, gs->WY, gs->WZ, gs->FX, gs->FY, gs->FZ, gs->TX, gs->TY, gs->TZ, gs->ffx, gs->ffy,
                 gs->ffz, gs->ftx, gs->fty, gs->ftz, gs->rel, gs->amount, gs->active, gs->excess, gs->cell, gs->dm};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
}

static int gas_build(gas3d *gs, const c3_scene *sc, const opts3f *o) {
    size_t n, np = (size_t)sc->np;
    int fail = 0, st, k;
    long where = -1;
    memset(gs, 0, sizeof *gs);
    gs->dx = o->cell;
    gs->dt = o->dt * o->lbm_every;
    gs->rho0 = 1;
    gs->rho_scale = o->rho_scale;
    gs->conv = o->rho_scale / (gs->dx * gs->dx * gs->dx);
    gas_size(o, sc, &gs->nx, &gs->ny, &gs->nz);
    gs->lo[0] = sc->cx - 0.5 * (gs->nx - 1) * gs->dx;
    gs->lo[1] = sc->cy - 0.5 * (gs->ny - 1) * gs->dx;
    gs->lo[2] = sc->z_lo - 0.5 * gs->dx;
    gs->fu = o->rho_gas * pow(gs->dx, 4) / (gs->dt * gs->dt);
    gs->tu = gs->fu * gs->dx;
    n = gas_cells(gs);
    if (n == 0) return LBM_ERR_INVALID_ARGUMENT;
    gs->g = lbm_default_grid3d();
    gs->g.work_bytes = lbm_work_bytes3d(gs->nx, gs->ny, gs->nz);
    gs->g.work = xalloc(gs->g.work_bytes, 1, &fail);
    gs->type = xalloc(n, 1, &fail);
    gs->frac = xalloc(n, sizeof(lbm_real), &fail);
    gs->owner = xalloc(n, sizeof(int), &fail);
#define C3F_L(p) (p) = (lbm_real *)xalloc(np, sizeof(lbm_real), &fail)
    C3F_L(gs->X); C3F_L(gs->Y); C3F_L(gs->Z); C3F_L(gs->R); C3F_L(gs->VX); C3F_L(gs->VY); C3F_L(gs->VZ);
    C3F_L(gs->WX); C3F_L(gs->WY); C3F_L(gs->WZ); C3F_L(gs->FX); C3F_L(gs->FY); C3F_L(gs->FZ);
    C3F_L(gs->TX); C3F_L(gs->TY); C3F_L(gs->TZ); C3F_L(gs->amount); C3F_L(gs->excess);
#undef C3F_L
#define C3F_D(p) (p) = (double *)xalloc(np, sizeof(double), &fail)
    C3F_D(gs->ffx); C3F_D(gs->ffy); C3F_D(gs->ffz); C3F_D(gs->ftx); C3F_D(gs->fty); C3F_D(gs->ftz); C3F_D(gs->rel);
#undef C3F_D
    gs->active = xalloc(np, 1, &fail);
    if (fail) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm_attach3d(&gs->g, gs->nx, gs->ny, gs->nz, gs->type)) != LBM_OK) return st;
    gs->g.collision = LBM_TRT;
    gs->g.tau = (lbm_real)lbm_tau_from_nu(o->nu, gs->dx, gs->dt);
    for (k = 0; k < 4; ++k) gs->g.face[k].kind = LBM_FACE_OUTFLOW;
    gs->g.face[4].kind = gs->g.face[5].kind = LBM_FACE_WALL;
    gs->s = lbm_default_spheres3d();
    gs->s.n = sc->np;
    gs->s.x = gs->X; gs->s.y = gs->Y; gs->s.z = gs->Z; gs->s.r = gs->R;
    gs->s.vx = gs->VX; gs->s.vy = gs->VY; gs->s.vz = gs->VZ;
    gs->s.wx = gs->WX; gs->s.wy = gs->WY; gs->s.wz = gs->WZ;
    gs->s.fx = gs->FX; gs->s.fy = gs->FY; gs->s.fz = gs->FZ;
    gs->s.tx = gs->TX; gs->s.ty = gs->TY; gs->s.tz = gs->TZ;
    {   /* the platen layers first, then the spheres, then the gas at rest */
        size_t c;
        for (c = 0; c < n; ++c) {
            int kk = (int)(c / ((size_t)gs->nx * (size_t)gs->ny));
            double zc = gs->lo[2] + kk * gs->dx;
            gs->type[c] = kk == 0 || kk == gs->nz - 1 || zc < sc->wpz[0] || zc > sc->wpz[1] ? LBM_SOLID : LBM_FLUID;
        }
    }
    if ((st = gas_map(gs, sc)) != LBM_OK) return st;
    gs->cap = lbm_release_capacity3d(&gs->g, &gs->s, REACH);
    gs->cell = xalloc(gs->cap, sizeof(long), &fail);
    gs->dm = xalloc(gs->cap, sizeof(lbm_real), &fail);
    if (fail || gs->cap == 0) return LBM_ERR_INVALID_ARGUMENT;
    if ((st = lbm_init_uniform3d(&gs->g, (lbm_real)gs->rho0, 0, 0, 0)) != LBM_OK) return st;
    if ((st = lbm_check3d(&gs->g, &where)) != LBM_OK) {
        fprintf(stderr, "crush3d_fluid: lbm_check3d at cell %ld\n", where);
        return st;
    }
    gs->e0 = gas_excess(gs);
    return LBM_OK;
}

/* One lattice step: platens, the spheres' map, the step, forces back in DEM units.
   tm[0] += the coupling's part (platens, map), tm[1] += lbm_step3d's. */
static int gas_step(gas3d *gs, const c3_scene *sc, double *tm) {
    double t0 = sup_now(), t1;
    int st, i;
    if ((st = gas_platens(gs, sc->wpz[0], sc->wpz[1])) != LBM_OK) return st;
    if ((st = gas_map(gs, sc)) != LBM_OK) return st;
    t1 = sup_now();
    st = lbm_step3d(&gs->g);
    tm[0] += t1 - t0;
    tm[1] += sup_now() - t1;
    if (st != LBM_OK) return st;
    for (i = 0; i < sc->np; ++i) {
        gs->ffx[i] = (double)gs->FX[i] * gs->fu;
        gs->ffy[i] = (double)gs->FY[i] * gs->fu;
        gs->ffz[i] = (double)gs->FZ[i] * gs->fu;
        gs->ftx[i] = (double)gs->TX[i] * gs->tu;
        gs->fty[i] = (double)gs->TY[i] * gs->tu;
        gs->ftz[i] = (double)gs->TZ[i] * gs->tu;
    }
    return LBM_OK;
}

/* speed (m/s; -1 in solid cells) and density (0 in solid cells) of every cell, and the
   velocity in m/s when ux is given */
static int gas_fields(const gas3d *gs, double *speed, double *rho, double *ux, double *uy, double *uz) {
    size_t n = gas_cells(gs), c;
    lbm_real *r = malloc(sizeof(lbm_real) * n), *lx = malloc(sizeof(lbm_real) * n),
             *ly = malloc(sizeof(lbm_real) * n), *lz = malloc(sizeof(lbm_real) * n);
    double s = gs->dx / gs->dt;
    int rc = 1;
    if (r && lx && ly && lz && lbm_moments3d(&gs->g, r, lx, ly, lz) == LBM_OK) {
        for (c = 0; c < n; ++c) {
            int solid = gs->type[c] == LBM_SOLID;
            double vx = solid ? 0 : s * (double)lx[c], vy = solid ? 0 : s * (double)ly[c], vz = solid ? 0 : s * (double)lz[c];
            if (speed) speed[c] = solid ? -1 : sqrt(vx * vx + vy * vy + vz * vz);
            if (rho) rho[c] = solid ? 0 : (double)r[c];
            if (ux) { ux[c] = vx; uy[c] = vy; uz[c] = vz; }
        }
        rc = 0;
    }
    free(r); free(lx); free(ly); free(lz);
    return rc;
}

/* ---- the record -------------------------------------------------------------------- */

typedef struct snap3f {
    double t, z_lo, z_hi;
    double *speed;      /* the slice's nx x nz cells, -1 solid */
    int n;
    double *x, *z, *rc; /* the circles where the slice cuts the spheres */
} snap3f;

typedef struct record3f {
    FILE *csv;
    char csv_path[1024];
    int frame, next_snap;
    long broken_total;
    double worst, mach_max, fmax, cenv_max;
    double t_dem, t_diff, t_couple, tm[2];
    double vtk_t[MAX_FRAMES];
    snap3f snap[N_SNAP];
} record3f;

static void record_free(record3f *rec) {
    int k;
    if (rec->csv) fclose(rec->csv);
    for (k = 0; k < N_SNAP; ++k) { free(rec->snap[k].speed); free(rec->snap[k].x); free(rec->snap[k].z); free(rec->snap[k].rc); }
}

/* the cell layer j through the core's axis */
static int slice_j(const gas3d *gs, const c3_scene *sc) { return (int)floor((sc->cy - gs->lo[1]) / gs->dx + 0.5); }

static int take_snap(snap3f *s, const c3_scene *sc, const gas3d *gs, double t) {
    size_t n = gas_cells(gs);
    double *speed = malloc(sizeof(double) * n), yp = gs->lo[1] + slice_j(gs, sc) * gs->dx;
    int i, k, m = 0;
    s->speed = malloc(sizeof(double) * (size_t)gs->nx * (size_t)gs->nz);
    s->x = malloc(sizeof(double) * (size_t)sc->np); s->z = malloc(sizeof(double) * (size_t)sc->np);
    s->rc = malloc(sizeof(double) * (size_t)sc->np);
    if (!speed || !s->speed || !s->x || !s->z || !s->rc || gas_fields(gs, speed, NULL, NULL, NULL, NULL)) {
        free(speed);
        fprintf(stderr, "crush3d_fluid: out of memory for a slice\n");
        return 1;
    }
    for (k = 0; k < gs->nz; ++k)
        for (i = 0; i < gs->nx; ++i)
            s->speed[(size_t)i + (size_t)gs->nx * (size_t)k] =
                speed[(size_t)i + (size_t)gs->nx * ((size_t)slice_j(gs, sc) + (size_t)gs->ny * (size_t)k)];
    for (i = 0; i < sc->np; ++i) {
        double dy = sc->y[i] - yp;
        if (fabs(dy) >= sc->rad[i]) continue;
        s->x[m] = sc->x[i]; s->z[m] = sc->z[i]; s->rc[m] = sqrt(sc->rad[i] * sc->rad[i] - dy * dy);
        m++;
    }
    s->n = m; s->t = t; s->z_lo = sc->wpz[0]; s->z_hi = sc->wpz[1];
    free(speed);
    return 0;
}

static int record_open(record3f *rec, const opts3f *o) {
    memset(rec, 0, sizeof *rec);
    if (!(rec->csv = sup_open_out(o->out, "crush3d_fluid_gas.csv", rec->csv_path, sizeof rec->csv_path))) return 1;
    fprintf(rec->csv, "t,held,fluid,outflow,released,initial,broken_bonds,platen_force,platen_gap,max_speed\n");
    return 0;
}

/* the spheres (as crush3d writes them, with the gas's c_env, force and torque) and the bonds */
static int write_vtu(const c3_scene *sc, const gas3d *gs, const char *dir, int frame, double t) {
    sup_vtk_array a[3];
    a[0] = sup_vtk_scalar("c_env", SUP_VTK_F64, sc->cenv);
    a[1] = sup_vtk_vector("fluid_force", SUP_VTK_F64, gs->ffx, gs->ffy, gs->ffz);
    a[2] = sup_vtk_vector("fluid_torque", SUP_VTK_F64, gs->ftx, gs->fty, gs->ftz);
    return c3_write_vtu(sc, dir, "crush3d_fluid", frame, t, 3, a);
}

/* the lattice as ImageData cells: density, velocity (m/s), speed, solid fraction, type */
static int write_vti(const gas3d *gs, const char *dir, int frame, double t) {
    char path[1024], title[128];
    size_t n = gas_cells(gs), c;
    double *speed = malloc(sizeof(double) * n), *rho = malloc(sizeof(double) * n), *eps = malloc(sizeof(double) * n);
    double *ux = malloc(sizeof(double) * n), *uy = malloc(sizeof(double) * n), *uz = malloc(sizeof(double) * n);
    int rc = 1;
    if (speed && rho && eps && ux && uy && uz && !gas_fields(gs, speed, rho, ux, uy, uz)) {
        sup_vtk_array a[5];
        for (c = 0; c < n; ++c) {
            if (speed[c] < 0) speed[c] = 0;
            eps[c] = gs->type[c] == LBM_SOLID ? 1 : (double)gs->frac[c];
        }
        a[0] = sup_vtk_scalar("density", SUP_VTK_F64, rho);
        a[1] = sup_vtk_vector("velocity", SUP_VTK_F64, ux, uy, uz);
        a[2] = sup_vtk_scalar("speed", SUP_VTK_F64, speed);
        a[3] = sup_vtk_scalar("solid_fraction", SUP_VTK_F64, eps);
        a[4] = sup_vtk_scalar("cell_type", SUP_VTK_U8, gs->type);
        snprintf(title, sizeof title, "coaldiff crush3d_fluid gas, t = %.17g (m, s; lattice density)", t);
        snprintf(path, sizeof path, "%s/crush3d_fluid_grid_%04d.vti", dir, frame);
        rc = sup_vti_cells3d(path, title, gs->nx, gs->ny, gs->nz, gs->lo[0] - 0.5 * gs->dx, gs->lo[1] - 0.5 * gs->dx,
                             gs->lo[2] - 0.5 * gs->dx, gs->dx, 5, a) != 0;
        if (rc) fprintf(stderr, "crush3d_fluid: cannot write %s\n", path);
    } else {
        fprintf(stderr, "crush3d_fluid: out of memory for VTK frame %d\n", frame);
    }
    free(speed); free(rho); free(eps); free(ux); free(uy); free(uz);
    return rc;
}

/* A CSV row with the budget check, a VTK frame and a slice where due. Failures. */
static int record_state(record3f *rec, const opts3f *o, const c3_scene *sc, const gas3d *gs, long step, int last) {
    double t = step * o->dt;
    int failures = 0;
    if (step % o->csv_steps == 0 || last) {
        cd_stats a;
        lbm_stats ls;
        double fl = gas_fluid(gs), out = gas_out(gs), e;
        if (cd_get_stats(&sc->d, &a) != CD_OK || lbm_get_stats3d(&gs->g, &ls) != LBM_OK) return 1;
        e = fabs(a.held + fl + out - sc->held0) / sc->held0;
        if (!(e <= rec->worst)) rec->worst = e;
        if (ls.mach > rec->mach_max) rec->mach_max = ls.mach;
        fprintf(rec->csv, "%.10g,%.17g,%.17g,%.17g,%.17g,%.17g,%ld,%.17g,%.10g,%.10g\n", t, a.held, fl, out, a.released,
                sc->held0, rec->broken_total, c3_platen_force(sc), c3_platen_gap(sc), ls.u_max * gs->dx / gs->dt);
    }
    if ((step % o->vtk_steps == 0 || last) && rec->frame < MAX_FRAMES) {
        rec->vtk_t[rec->frame] = t;
        failures += write_vti(gs, o->out, rec->frame, t);
        failures += write_vtu(sc, gs, o->out, rec->frame, t);
        rec->frame++;
    }
    while (rec->next_snap < N_SNAP) {
        long at = (long)floor((rec->next_snap + 1) * o->n_steps / (double)N_SNAP + 0.5);
        if (step < at && !last) break;
        failures += take_snap(&rec->snap[rec->next_snap++], sc, gs, t);
    }
    return failures;
}

/* ---- the run ----------------------------------------------------------------------- */

static int one_step(c3_scene *sc, gas3d *gs, const opts3f *o, record3f *rec, long step) {
    double ta = sup_now(), tb;
    int st, k, i;
    memset(gs->rel, 0, sizeof(double) * (size_t)sc->np);
    if ((st = cd_advance(&sc->d, CD_EULER, o->dt)) != CD_OK) {
        fprintf(stderr, "crush3d_fluid: diffusion at step %ld: %s\n", step, cd_status_message(st));
        return 1;
    }
    tb = sup_now();
    rec->t_diff += tb - ta;
    if ((st = gas_sources(gs, sc)) != LBM_OK) {
        fprintf(stderr, "crush3d_fluid: sources at step %ld: %s\n", step, lbm_status_message(st));
        return 1;
    }
    ta = sup_now();
    rec->t_couple += ta - tb;
    if ((st = dem_step3d(&sc->s, o->dt)) != DEM_OK) {
        fprintf(stderr, "crush3d_fluid: step %ld: %s\n", step, dem_status_message(st));
        return 1;
    }
    tb = sup_now();
    rec->t_dem += tb - ta;
    if ((k = c3_break_bonds(sc, &o->p)) < 0) return 1;
    rec->broken_total += k;
    ta = sup_now();
    rec->t_diff += ta - tb;
    if ((step + 1) % o->lbm_every == 0) {
        if ((st = gas_step(gs, sc, rec->tm)) != LBM_OK) {
            fprintf(stderr, "crush3d_fluid: lattice step at step %ld: %s\n", step, lbm_status_message(st));
            return 1;
        }
        for (i = 0; i < sc->np; ++i) {
            double f = sqrt(gs->ffx[i] * gs->ffx[i] + gs->ffy[i] * gs->ffy[i] + gs->ffz[i] * gs->ffz[i]);
            if (f > rec->fmax) rec->fmax = f;
        }
    }
    ta = sup_now();
    if ((st = gas_cenv(gs, sc)) != LBM_OK) {
        fprintf(stderr, "crush3d_fluid: c_env at step %ld: %s\n", step, lbm_status_message(st));
        return 1;
    }
    for (i = 0; i < sc->np; ++i) if (sc->cenv[i] > rec->cenv_max) rec->cenv_max = sc->cenv[i];
    rec->t_couple += sup_now() - ta;
    return 0;
}

static int run(c3_scene *sc, gas3d *gs, const opts3f *o, record3f *rec, long *steps) {
    sup_progress prog;
    long step;
    int failures = 0, st = 0;
    sup_progress_start(&prog, "crush3d_fluid", (double)o->n_steps);
    if (gas_cenv(gs, sc) != LBM_OK) return 1;
    for (step = 0;; ++step) {
        int last = step >= o->n_steps;
        failures += record_state(rec, o, sc, gs, step, last);
        if (last) break;
        if ((st = one_step(sc, gs, o, rec, step)) != 0) break;
        if (step % 16 == 0) sup_progress_update(&prog, (double)step);
    }
    sup_progress_end(&prog);
    *steps = step;
    return failures + (st != 0);
}

/* ---- the slice figure -------------------------------------------------------------- */

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static int write_slice(const record3f *rec, const gas3d *gs, const char *dir) {
    double x_lo = gs->lo[0] - 0.5 * gs->dx, x_hi = gs->lo[0] + (gs->nx - 0.5) * gs->dx;
    double z_lo = gs->lo[2] - 0.5 * gs->dx, z_hi = gs->lo[2] + (gs->nz - 0.5) * gs->dx;
    double scale = 640.0 / (z_hi - z_lo), margin = 20, bar = 120, vmax = 0, vtop = 0;
    int panel_w = (int)((x_hi - x_lo) * scale), panel_h = (int)((z_hi - z_lo) * scale);
    int w = (int)(N_SNAP * (panel_w + margin) + margin + bar), h = panel_h + 60, k, i, j;
    size_t ns = (size_t)gs->nx * (size_t)gs->nz, na = 0, c;
    double *all = malloc(sizeof(double) * ns * N_SNAP);
    sup_image im = sup_image_alloc(w, h);
    char label[128];
    if (!im.rgb || !all) {
        fprintf(stderr, "crush3d_fluid: out of memory for crush3d_fluid_slice.png\n");
        free(all); sup_image_free(&im);
        return 1;
    }
    /* one scale for the three panels: up to the 99.5th percentile of the gas speeds */
    for (k = 0; k < N_SNAP; ++k)
        for (c = 0; rec->snap[k].speed && c < ns; ++c)
            if (rec->snap[k].speed[c] >= 0) {
                all[na++] = rec->snap[k].speed[c];
                if (rec->snap[k].speed[c] > vtop) vtop = rec->snap[k].speed[c];
            }
    if (na > 0) {
        qsort(all, na, sizeof(double), cmp_double);
        vmax = all[(size_t)(0.995 * (double)(na - 1))];
    }
    free(all);
    if (!(vmax > 0)) vmax = vtop > 0 ? vtop : 1;
    sup_fill(&im, 255, 255, 255);
    for (k = 0; k < N_SNAP; ++k) {
        const snap3f *s = &rec->snap[k];
        double ox = margin + k * (panel_w + margin), oy = 40;
        if (!s->speed) continue;
#define PX(xx) (ox + ((xx) - x_lo) * scale)
#define PY(zz) (oy + (z_hi - (zz)) * scale)
        snprintf(label, sizeof label, "t = %.3g s", s->t);
        sup_text(&im, (int)ox, 10, 2, label, 0, 0, 0);
        for (j = 0; j < gs->nz; ++j)
            for (i = 0; i < gs->nx; ++i) {
                double v = s->speed[(size_t)i + (size_t)gs->nx * (size_t)j];
                double xc = gs->lo[0] + i * gs->dx, zc = gs->lo[2] + j * gs->dx;
                int x0 = (int)floor(PX(xc - 0.5 * gs->dx)), x1 = (int)floor(PX(xc + 0.5 * gs->dx)) - 1;
                int y0 = (int)floor(PY(zc + 0.5 * gs->dx)), y1 = (int)floor(PY(zc - 0.5 * gs->dx)) - 1;
                unsigned char rgb[3];
                if (v < 0) { rgb[0] = rgb[1] = rgb[2] = 110; }
                else sup_colormap(v < vmax ? v / vmax : 1, rgb);
                sup_rect(&im, x0, y0, x1, y1, rgb[0], rgb[1], rgb[2]);
            }
        for (i = 0; i < s->n; ++i) { /* the cut circles, white */
            int e;
            for (e = 0; e < 24; ++e) {
                double a0 = 2 * PI * e / 24, a1 = 2 * PI * (e + 1) / 24;
                sup_line(&im, PX(s->x[i] + s->rc[i] * cos(a0)), PY(s->z[i] + s->rc[i] * sin(a0)),
                         PX(s->x[i] + s->rc[i] * cos(a1)), PY(s->z[i] + s->rc[i] * sin(a1)), 1.0, 255, 255, 255);
            }
        }
#undef PX
#undef PY
    }
    sup_colorbar(&im, w - (int)bar + 20, 60, w - (int)bar + 45, 60 + panel_h / 2, 0, vmax, 6, "|u|");
    snprintf(label, sizeof label, "gas speed |u|\n(m/s)\nred: >= %.3g\n(99.5th\npercentile;\nmax %.3g)", vmax, vtop);
    sup_text(&im, w - (int)bar + 4, 80 + panel_h / 2, 1, label, 0, 0, 0);
    sup_text(&im, w - (int)bar + 4, 200 + panel_h / 2, 1,
             "slice y = axis\nwhite: spheres\ncut by it\ngrey: platens\n\nsides: outflow", 0, 0, 0);
    return c3_write_png(&im, dir, "crush3d_fluid_slice.png", "crush3d_fluid");
}

/* ---- checks ------------------------------------------------------------------------ */

/* before the packing: the options that involve more than one. 0 or 2. */
static int check_options(const opts3f *o) {
    double h = c3_height_estimate(&o->p);
    if (!(o->p.r_min <= o->p.r_max)) {
        fprintf(stderr, "crush3d_fluid: --r-min %g is above --r-max %g\n", o->p.r_min, o->p.r_max);
        return 2;
    }
    if (o->p.n > 100000 && !o->force) {
        fprintf(stderr, "crush3d_fluid: --n %d: more than 1e5 spheres (--force runs it anyway)\n", o->p.n);
        return 2;
    }
    if (!(2 * o->p.speed * o->t_end <= 0.25 * h)) {
        fprintf(stderr, "crush3d_fluid: --speed %g with --t-end %g closes the platens by %.4g m, more than a quarter "
                "of the core's height (about %.4g m)\n", o->p.speed, o->t_end, 2 * o->p.speed * o->t_end, h);
        return 2;
    }
    if (!(o->t_end / o->vtk_every <= 1000) || !(o->t_end / o->csv_every <= 1e6)) {
        fprintf(stderr, "crush3d_fluid: --t-end %g with --vtk-every %g and --csv-every %g asks for more than 1000 VTK "
                "frames or 1e6 CSV rows\n", o->t_end, o->vtk_every, o->csv_every);
        return 2;
    }
    return 0;
}

/* after the packing: the step, the work, the lattice, tau. 0, 1 or 2. */
static int plan(opts3f *o, const c3_scene *sc) {
    double dt_crit, steps, rho, modulus = c3_affine_modulus(sc, &rho), tau, cells, updates;
    int nx, ny, nz, st;
    o->wave = sqrt(modulus / rho);
    if (!(o->p.speed <= 1e-3 * o->wave)) {
        fprintf(stderr, "crush3d_fluid: --speed %g is above 1e-3 x the wave speed %.4g m/s of this core (the loading "
                "must be quasi-static)\n", o->p.speed, o->wave);
        return 2;
    }
    if ((st = dem_critical_dt3d(&sc->s, &dt_crit)) != DEM_OK) {
        fprintf(stderr, "crush3d_fluid: %s\n", dem_status_message(st));
        return 1;
    }
    steps = ceil(o->t_end / (o->dt_frac * dt_crit) - 1e-9);
    if (!(steps * sc->np <= C3F_WORK_LIMIT) && !o->force) {
        fprintf(stderr, "crush3d_fluid: %.3g steps of %d spheres is above the limit of %.3g sphere steps (--force runs "
                "it anyway)\n", steps, sc->np, C3F_WORK_LIMIT);
        return 2;
    }
    if (!(steps <= 1e12)) { fprintf(stderr, "crush3d_fluid: %.3g steps, too many\n", steps); return 2; }
    o->n_steps = steps < 1 ? 1 : (long)steps;
    o->dt = o->t_end / (double)o->n_steps;
    if (o->lbm_every > o->n_steps) {
        fprintf(stderr, "crush3d_fluid: --lbm-every %d is more than the %ld mechanical steps of the run\n", o->lbm_every,
                o->n_steps);
        return 2;
    }
    tau = lbm_tau_from_nu(o->nu, o->cell, o->dt * o->lbm_every);
    if (!(tau >= 0.505 && tau <= 50)) {
        fprintf(stderr, "crush3d_fluid: --nu %g with --cell %g and the lattice step %.5g s (--lbm-every %d x dt %.5g) "
                "gives tau = %.6g, outside [0.505, 50]\n", o->nu, o->cell, o->dt * o->lbm_every, o->lbm_every, o->dt,
                tau);
        return 2;
    }
    gas_size(o, sc, &nx, &ny, &nz);
    cells = (double)nx * ny * nz;
    updates = cells * (double)(o->n_steps / o->lbm_every);
    if (!o->force && (cells > C3F_CELLS_LIMIT || updates > C3F_UPDATES_LIMIT)) {
        fprintf(stderr, "crush3d_fluid: --cell %g and --margin %g give a lattice of %d x %d x %d = %.3g cells, %.3g "
                "cell updates, above the limits of %.3g cells and %.3g updates (--force runs it anyway)\n", o->cell,
                o->margin, nx, ny, nz, cells, updates, C3F_CELLS_LIMIT, C3F_UPDATES_LIMIT);
        return 2;
    }
    o->csv_steps = (long)floor(o->csv_every / o->dt + 0.5);
    if (o->csv_steps < 1) o->csv_steps = 1;
    o->vtk_steps = o->csv_steps * (long)floor(o->vtk_every / o->csv_every + 0.5);
    if (o->vtk_steps < o->csv_steps) o->vtk_steps = o->csv_steps;
    if (!((double)(o->n_steps / o->vtk_steps) + 2 <= MAX_FRAMES)) {
        fprintf(stderr, "crush3d_fluid: --vtk-every %g gives more than %d VTK frames\n", o->vtk_every, MAX_FRAMES);
        return 2;
    }
    return 0;
}

/* ---- main -------------------------------------------------------------------------- */

int main(int argc, char **argv) {
    opts3f o;
    c3_scene sc;
    gas3d gs;
    record3f rec;
    long steps = 0;
    double t0, all, seconds, peak = 0;
    int st, failures, bad = 0;
    sup_option opts[] = {
        C3_RUN_OPTIONS(o),
        {"--cell", SUP_OPT_DOUBLE, &o.cell, NULL, 0, "lattice cell size (m)", SUP_MIN | SUP_MAX, 0.1, 2},
        {"--margin", SUP_OPT_DOUBLE, &o.margin, NULL, 0, "gas between the core's side and the outflow faces (m)",
         SUP_MIN | SUP_MAX, 1, 1000},
        {"--lbm-every", SUP_OPT_INT, &o.lbm_every, NULL, 0, "mechanical steps per lattice step", SUP_MIN | SUP_MAX, 1,
         1000},
        {"--nu", SUP_OPT_DOUBLE, &o.nu, NULL, 0, "gas kinematic viscosity (m^2/s; sets tau)", SUP_MIN_OPEN | SUP_MAX, 0,
         1e6},
        {"--rho-scale", SUP_OPT_DOUBLE, &o.rho_scale, NULL, 0,
         "lattice density excess per unit concentration: c_env = (rho - 1) / rho_scale", SUP_MIN_OPEN | SUP_MAX, 0, 1e3},
        {"--rho-gas", SUP_OPT_DOUBLE, &o.rho_gas, NULL, 0,
         "gas density at lattice rho = 1 over the spheres' density (scales the fluid force; 0: no force)",
         SUP_MIN | SUP_MAX, 0, 1e3},
        {"--out", SUP_OPT_STRING, &o.out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
        {"--force", SUP_OPT_FLAG, &o.force, NULL, 0, "run even above the work and lattice limits", SUP_RANGE_NONE, 0, 0},
    };
    memset(&o, 0, sizeof o);
    o.p = c3_default_params("crush3d_fluid", 500);
    o.t_end = 3.5; o.dt_frac = 0.15; o.csv_every = 0.05; o.vtk_every = 1; o.out = "out";
    o.cell = 0.5; o.margin = 3; o.lbm_every = 3; o.nu = 24; o.rho_scale = 0.1; o.rho_gas = 1e-3;
    memset(&rec, 0, sizeof rec);

    st = sup_parse(argc, argv, "crush3d_fluid",
                   "The bonded 3D core of crush3d crushed between its platens inside a D3Q19 lattice Boltzmann gas, "
                   "coupled both ways.",
                   opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? sup_check_stdout("crush3d_fluid") : 2;
    if ((st = check_options(&o)) != 0) return st;
    if (c3_build(&sc, &o.p)) { c3_free(&sc); return 1; }
    if ((st = plan(&o, &sc)) != 0) { c3_free(&sc); return st; }
    if ((st = dem_prepare3d(&sc.s)) != DEM_OK) {
        fprintf(stderr, "crush3d_fluid: %s\n", dem_status_message(st));
        c3_free(&sc);
        return 1;
    }
    if ((st = gas_build(&gs, &sc, &o)) != LBM_OK) {
        fprintf(stderr, "crush3d_fluid: the gas: %s\n", lbm_status_message(st));
        gas_free(&gs); c3_free(&sc);
        return 1;
    }
    /* the gas pushes and turns the spheres, and takes what each releases */
    sc.s.p.fx_ext = gs.ffx; sc.s.p.fy_ext = gs.ffy; sc.s.p.fz_ext = gs.ffz;
    sc.s.p.tx_ext = gs.ftx; sc.s.p.ty_ext = gs.fty; sc.s.p.tz_ext = gs.ftz;
    sc.d.p.released_each = gs.rel;
    if (sup_mkdir_p(o.out) || record_open(&rec, &o)) { record_free(&rec); gas_free(&gs); c3_free(&sc); return 1; }
    printf("crush3d_fluid: %d spheres (of %d packed in %.1f s), %d bonds, radius %.4g m, height %.4g m; dt %.5g, %ld "
           "steps; platens %g m/s each (wave speed %.4g m/s)\n", sc.np, sc.n_packed, sc.pack_seconds, sc.nb, sc.radius,
           sc.h0, o.dt, o.n_steps, o.p.speed, o.wave);
    printf("crush3d_fluid: lattice %d x %d x %d = %zu cells of dx = %g m (sphere radius %g to %g cells), lattice dt = "
           "%d dt = %.5g s, %ld lattice steps\n", gs.nx, gs.ny, gs.nz, gas_cells(&gs), gs.dx, o.p.r_min / gs.dx,
           o.p.r_max / gs.dx, o.lbm_every, gs.dt, o.n_steps / o.lbm_every);
    printf("crush3d_fluid: nu %g m^2/s -> tau %.4f (TRT, Lambda 1/4); sound speed %.4g m/s; c_env = (rho - 1) / %g; "
           "gas density %g: force unit %.4g N, torque unit %.4g N m; side faces outflow, platens solid layers\n", o.nu,
           (double)gs.g.tau, gs.dx / (sqrt(3.0) * gs.dt), gs.rho_scale, o.rho_gas, gs.fu, gs.tu);
    t0 = sup_now();
    failures = run(&sc, &gs, &o, &rec, &steps);
    seconds = sup_now() - t0;
    if (sup_close_out(rec.csv, rec.csv_path)) failures++;
    rec.csv = NULL;
    all = rec.t_dem + rec.t_diff + rec.t_couple + rec.tm[0] + rec.tm[1];
    if (!(all > 0)) all = 1;
    {
        cd_stats a;
        cd_get_stats(&sc.d, &a);
        printf("crush3d_fluid: %ld mechanical and %ld lattice steps in %.1f s; %ld of %d bonds broken (%.1f%%)\n", steps,
               gs.g.steps, seconds, rec.broken_total, sc.nb, 100.0 * rec.broken_total / sc.nb);
        printf("crush3d_fluid: cost: DEM %.2f s, diffusion %.2f s, coupling %.2f s (sources, c_env: %.2f s; platen "
               "layers and lbm_psm_map3d: %.2f s), fluid (lbm_step3d) %.2f s\n", rec.t_dem, rec.t_diff,
               rec.t_couple + rec.tm[0], rec.t_couple, rec.tm[0], rec.tm[1]);
        printf("bench: crush3d_fluid_cost_dem %.3f s %.1f%%\n", rec.t_dem, 100 * rec.t_dem / all);
        printf("bench: crush3d_fluid_cost_diffusion %.3f s %.1f%%\n", rec.t_diff, 100 * rec.t_diff / all);
        printf("bench: crush3d_fluid_cost_coupling %.3f s %.1f%%\n", rec.t_couple + rec.tm[0],
               100 * (rec.t_couple + rec.tm[0]) / all);
        printf("bench: crush3d_fluid_cost_fluid %.3f s %.1f%%\n", rec.tm[1], 100 * rec.tm[1] / all);
        peak = c3_platen_force(&sc);
        printf("crush3d_fluid: at t = %g: held %.4f, in the gas %.4f, out through the sides %.4f of the initial "
               "amount (released %.4f); platen force %.4g N\n", steps * o.dt, a.held / sc.held0,
               gas_fluid(&gs) / sc.held0, gas_out(&gs) / sc.held0, a.released / sc.held0, peak);
    }
    printf("crush3d_fluid: highest Mach number at the CSV rows %.3g; highest c_env %.4g; largest fluid force on a "
           "sphere %.3g N\n", rec.mach_max, rec.cenv_max, rec.fmax);
    printf("crush3d_fluid: worst |held + fluid + outflow - initial| / initial at the CSV rows: %.2e\n", rec.worst);
    if (!(rec.worst <= 1e-12)) { fprintf(stderr, "crush3d_fluid: the amount budget is off by more than 1e-12\n"); bad = 1; }
    if (rec.mach_max >= 0.1) { fprintf(stderr, "crush3d_fluid: Mach number %.3g >= 0.1\n", rec.mach_max); bad = 1; }
    failures += write_slice(&rec, &gs, o.out);
    {
        static const char *const stems[3] = {"crush3d_fluid_grid", "crush3d_fluid_particles", "crush3d_fluid_bonds"};
        static const char *const exts[3] = {"vti", "vtu", "vtu"};
        failures += c3_write_pvd(o.out, "crush3d_fluid", rec.frame, rec.vtk_t, 3, stems, exts);
    }
    printf("crush3d_fluid: wrote %s/{crush3d_fluid_gas.csv, crush3d_fluid_slice.png, crush3d_fluid_grid_0000..%04d.vti, "
           "crush3d_fluid_{particles,bonds}_0000..%04d.vtu, crush3d_fluid.pvd}\n", o.out, rec.frame - 1, rec.frame - 1);
    record_free(&rec);
    gas_free(&gs);
    c3_free(&sc);
    failures += sup_check_stdout("crush3d_fluid");
    return failures || bad ? 1 : 0;
}
