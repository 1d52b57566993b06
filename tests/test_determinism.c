/* test_determinism.c - bitwise determinism of the crushing and the coupled scene, in the
   manner of Box2D's test/test_determinism.c: build a scene with the library's calls, run
   a fixed number of steps, hash the whole state and compare with a hash stored here.

   THE SCENES (built here with library calls; nothing from examples/ is included)
   crush  examples/crush.c's sample and parameters: the paper's sealed hexagonal
          packing of 68 rows x 30 columns (2006 disks of r = 1, 5824 links), every
          touching pair bonded (dem_hex_build, dem_bonds_init) with the seeded spread
          of strengths (SplitMix64, seed 1, factor 1 + 0.3 (2u - 1)), bond kn 1e4,
          ks = kb = 0.2 kn, lambda 1, tensile 60, shear 70; contacts kn 1e4,
          kt 0.25 kn, restitution 0.5, friction 0.5 (plates 0.5); local damping 0.7,
          skin 0.2; two velocity-driven plates; diffusion along the intact bonds
          (D_p = 6, c = 1 at t = 0, measure 2 sqrt(3), the surface exposed by
          cd_surface_from_coordination(z = 6) and cd_expose_surface, broken bonds
          opened by cd_open_links), one explicit Euler cd_advance per mechanical
          step of dt = the largest step <= 0.15 dem_critical_dt dividing T_END.
          What differs from crush.c: the plates close at CRUSH_SPEED = 1 each
          (20 x crush.c's 0.05), so that bonds break after a few hundred steps
          instead of ~7600 (t ~ 13), and the run stops at T_END = 1.2 (~700 steps,
          a few hundred bonds broken).
   fluid  examples/crush_fluid.c's coupling around the same sample: a D2Q9 TRT gas
          (lbm.h; nu 24 -> tau from lbm_tau_from_nu, Lambda 1/4), LBM_EDGE_PRESSURE
          at rho 1 on the left and right edges, the plates as LBM_SOLID rows that
          advance with lbm_cover_cell (excess mass handed inward), every disk an
          LBM_PARTIAL disk (lbm_psm_map), each exposed particle's release
          (released_each) into the gas next to it (lbm_release, reach 1 cell), c_env
          from the gas (lbm_sample, rho_scale 0.1), the gas force and torque back
          into dem.h as external forces (rho_gas 1e-3). Reduced: a lattice cell of
          FLUID_DX = 1 r (crush_fluid.c: 0.5 r) and a margin of 4 r (10 r): a
          69 x 121 lattice; the plates at CRUSH_SPEED, to T_END as above.

   THE HASH: FNV-1a (64 bit) over the bytes of every value of the state, in this
   fixed order, each double as its IEEE bits in little-endian byte order:
     dem.h     per disk x, y, vx, vy, theta, omega, fx, fy, torque; per bond rest, ai,
               aj, broken; the contact list (n, then i, j, bond, ut of each entry);
               per wall px, py, vx, vy, fx, fy; t, n_broken_total, rebuilds,
               n_touching, the broken-bond count of this program
     coaldiff  per particle c, k_env, role (and c_env, released_each in the coupled
               scene); per link g; released, rounding, dt_max
     lbm.h     (coupled) every population f[0..8] of every cell, cell types, PSM
               fractions and owners, outflow[2], outflow_y[2], added, removed,
               wall_force[2], steps; each disk's fluid force and torque (DEM units),
               each particle's c_env; the gas put in and the ambient gas the plates
               took
   Checked: the hash of each scene equals the stored one, and a second build and run
   in the same process gives it again; bonds broke and gas moved (released > 0, gas
   in the lattice); the amount budgets close (coaldiff: held + released = initial;
   coupled: held + in fluid + outflow = initial, relative 1e-10).

   The stored hashes hold for x86-64 (SSE2 doubles, no -march), gcc and clang, -O0
   and -O2 (.ci/run builds and runs all four). A hash moves when any result moves by
   one bit: a change to a force law, an integrator, the order of a sum, a parameter
   here. Such a change is deliberate: run this test, check that the scenes still
   behave (the other checks here pass, make crush and make crush-fluid look the same),
   put the new hashes printed by the failing check into CRUSH_HASH / FLUID_HASH below,
   and say in the commit message that the change moves the determinism hashes and why.
   A hash that differs between compilers or optimisation levels is a bug (an
   uninitialised value, an order that depends on addresses, contraction into FMA, ...). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coaldiff.h"
#include "dem.h"
#include "lbm.h"

#define CRUSH_HASH 0x5ead6a4312d0999dULL
#define FLUID_HASH 0x9045374fe0a1f1f4ULL

#define CRUSH_SPEED 1.0
#define T_END 1.2
#define FLUID_DX 1.0
#define FLUID_MARGIN 4.0

#define DET_PI 3.14159265358979323846
#define DET_SQRT3 1.7320508075688772

/* ---- FNV-1a over the state ------------------------------------------------------ */

typedef struct det_hash {
    uint64_t h;
} det_hash;

static void det_bytes(det_hash *d, const unsigned char *b, size_t n) {
    size_t k;
    for (k = 0; k < n; ++k) {
        d->h ^= b[k];
        d->h *= 0x100000001b3ULL;
    }
}
static void det_u64(det_hash *d, uint64_t v) {
    unsigned char b[8];
    int k;
    for (k = 0; k < 8; ++k) b[k] = (unsigned char)(v >> (8 * k));
    det_bytes(d, b, 8);
}
static void det_double(det_hash *d, double v) {
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    det_u64(d, u);
}
static void det_long(det_hash *d, long v) { det_u64(d, (uint64_t)(int64_t)v); }
static void det_doubles(det_hash *d, const double *v, size_t n) {
    size_t k;
    for (k = 0; k < n; ++k) det_double(d, v[k]);
}
static void det_ints(det_hash *d, const int *v, size_t n) {
    size_t k;
    for (k = 0; k < n; ++k) det_long(d, v[k]);
}

/* ---- the crushing scene ------------------------------------------------------------ */

/* SplitMix64, as examples/crush_scene.h seeds the strength factors */
static double det_uniform(unsigned long long *state) {
    unsigned long long z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

typedef struct crush {
    int np, nl, cap, broken_total;
    double *x, *y, *vx, *vy, *th, *om, *fx, *fy, *tq, *rad, *mass, *inert;
    double *rest, *ai, *aj, *strength, *cut;
    unsigned char *broken, *role;
    int *li, *lj, *ci, *cj, *cb, *blist;
    double wpx[2], wpy[2], wnx[2], wny[2], wvx[2], wvy[2], wfx[2], wfy[2];
    double *c, *g, *kenv, *cenv, *ksurf, *rel;
    dem_system s;
    cd_system d;
    cd_exposure e;
    double width, h0, held0, dt;
    long steps;
    int fail;
} crush;

static void *det_calloc(size_t n, size_t size, int *fail) {
    void *p = calloc(n ? n : 1, size);
    if (!p) *fail = 1;
    return p;
}

/* The sample, its bonds, plates and diffusion; 0 on success. */
static int crush_build(crush *sc) {
    dem_hex h = dem_default_hex();
    unsigned long long rng = 1ULL * 0x2545F4914F6CDD1DULL + 12345; /* seed 1 */
    const double kn = 1e4, dp = 6, spread = 0.3;
    double dt_crit = 0;
    size_t n, nl;
    int i, k, fail = 0;
    memset(sc, 0, sizeof *sc);
    h.rows = 68; h.cols = 30; h.radius = 1; h.periodic_x = 0;
    if (dem_hex_counts(&h, &sc->np, &sc->nl) != DEM_OK) return 1;
    n = (size_t)sc->np;
    nl = (size_t)sc->nl;
    sc->cap = 8 * sc->np + 256;
#define A(p, cnt, T) (p) = (T *)det_calloc((cnt), sizeof(T), &fail)
    A(sc->x, n, double); A(sc->y, n, double); A(sc->vx, n, double); A(sc->vy, n, double);
    A(sc->th, n, double); A(sc->om, n, double); A(sc->fx, n, double); A(sc->fy, n, double);
    A(sc->tq, n, double); A(sc->rad, n, double); A(sc->mass, n, double); A(sc->inert, n, double);
    A(sc->rest, nl, double); A(sc->ai, nl, double); A(sc->aj, nl, double); A(sc->strength, nl, double);
    A(sc->broken, nl, unsigned char); A(sc->li, nl, int); A(sc->lj, nl, int); A(sc->blist, nl, int);
    A(sc->ci, (size_t)sc->cap, int); A(sc->cj, (size_t)sc->cap, int); A(sc->cb, (size_t)sc->cap, int);
    A(sc->cut, (size_t)sc->cap, double);
    A(sc->c, n, double); A(sc->g, nl, double); A(sc->kenv, n, double); A(sc->cenv, n, double);
    A(sc->ksurf, n, double); A(sc->rel, n, double); A(sc->role, n, unsigned char);
#undef A
    if (fail) return 1;
    if (dem_hex_build(&h, sc->x, sc->y, NULL, sc->np, sc->li, sc->lj, sc->nl) != DEM_OK) return 1;
    sc->width = dem_hex_width(&h);
    sc->h0 = 2 + (h.rows - 1) * DET_SQRT3;
    for (i = 0; i < sc->np; ++i) {
        sc->rad[i] = 1;
        sc->mass[i] = DET_PI;
        sc->inert[i] = dem_disk_inertia(sc->mass[i], sc->rad[i]);
    }
    for (k = 0; k < sc->nl; ++k) sc->strength[k] = 1 + spread * (2 * det_uniform(&rng) - 1);

    sc->s = dem_default_system();
    sc->s.p.n = sc->np; sc->s.p.x = sc->x; sc->s.p.y = sc->y; sc->s.p.vx = sc->vx; sc->s.p.vy = sc->vy;
    sc->s.p.theta = sc->th; sc->s.p.omega = sc->om; sc->s.p.fx = sc->fx; sc->s.p.fy = sc->fy;
    sc->s.p.torque = sc->tq; sc->s.p.radius = sc->rad; sc->s.p.mass = sc->mass; sc->s.p.inertia = sc->inert;
    sc->s.b.n = sc->nl; sc->s.b.i = sc->li; sc->s.b.j = sc->lj; sc->s.b.rest = sc->rest;
    sc->s.b.ai = sc->ai; sc->s.b.aj = sc->aj; sc->s.b.broken = sc->broken; sc->s.b.strength = sc->strength;
    /* wall 0: the bottom plate (normal up, moving up); wall 1: the top plate */
    sc->wny[0] = 1; sc->wvy[0] = CRUSH_SPEED;
    sc->wpy[1] = sc->h0; sc->wny[1] = -1; sc->wvy[1] = -CRUSH_SPEED;
    sc->s.w.n = 2; sc->s.w.px = sc->wpx; sc->s.w.py = sc->wpy; sc->s.w.nx = sc->wnx; sc->s.w.ny = sc->wny;
    sc->s.w.vx = sc->wvx; sc->s.w.vy = sc->wvy; sc->s.w.fx = sc->wfx; sc->s.w.fy = sc->wfy;
    sc->s.c.cap = sc->cap; sc->s.c.i = sc->ci; sc->s.c.j = sc->cj; sc->s.c.bond = sc->cb; sc->s.c.ut = sc->cut;
    sc->s.broken_list = sc->blist; sc->s.broken_cap = sc->nl;
    sc->s.prm.bond_kn = kn; sc->s.prm.bond_ks = 0.2 * kn; sc->s.prm.bond_kb = 0.2 * kn;
    sc->s.prm.bond_lambda = 1;
    sc->s.prm.bond_tensile_strength = 60; sc->s.prm.bond_shear_strength = 70;
    sc->s.prm.contact_kn = kn; sc->s.prm.contact_kt = 0.25 * kn;
    sc->s.prm.restitution = 0.5; sc->s.prm.friction = 0.5; sc->s.prm.wall_friction = 0.5;
    sc->s.prm.local_damping = 0.7; sc->s.prm.viscous_damping = 0; sc->s.prm.skin = 0.2;
    sc->s.work_bytes = dem_work_bytes(&sc->s);
    sc->s.work = det_calloc(sc->s.work_bytes, 1, &fail);
    if (fail || dem_bonds_init(&sc->s) != DEM_OK || dem_check(&sc->s, NULL) != DEM_OK) return 1;

    for (k = 0; k < sc->nl; ++k) sc->g[k] = dp;
    for (i = 0; i < sc->np; ++i) sc->c[i] = 1;
    sc->d = cd_default_system();
    sc->d.p.n = sc->np; sc->d.p.c = sc->c; sc->d.p.measure_all = dem_hex_cell_area(1.0);
    sc->d.p.role = sc->role; sc->d.p.k_env = sc->kenv; sc->d.p.c_env = sc->cenv;
    sc->d.l.n = sc->nl; sc->d.l.i = sc->li; sc->d.l.j = sc->lj; sc->d.l.g = sc->g;
    sc->d.work_bytes = cd_work_bytes(&sc->d, CD_EULER);
    sc->d.work = det_calloc(sc->d.work_bytes, 1, &fail);
    if (fail) return 1;
    sc->e = cd_default_exposure();
    sc->e.k_surface = sc->ksurf; sc->e.open_all = dp;
    sc->e.k_env = sc->kenv; sc->e.role = sc->role; sc->e.g = sc->g;
    if (cd_surface_from_coordination(&sc->d, 6, dp, sc->ksurf) != CD_OK || cd_expose_surface(&sc->d, &sc->e) != CD_OK ||
        cd_check(&sc->d, NULL) != CD_OK || cd_prepare(&sc->d) != CD_OK)
        return 1;
    {
        cd_stats st;
        if (cd_get_stats(&sc->d, &st) != CD_OK) return 1;
        sc->held0 = st.held;
    }
    /* the largest step <= 0.15 dt_crit that divides T_END (crush.c's rule) */
    if (dem_critical_dt(&sc->s, &dt_crit) != DEM_OK) return 1;
    sc->steps = (long)ceil(T_END / (0.15 * dt_crit) - 1e-9);
    sc->dt = T_END / (double)sc->steps;
    return dem_prepare(&sc->s) != DEM_OK;
}

static void crush_free(crush *sc) {
    void *v[] = {sc->x, sc->y, sc->vx, sc->vy, sc->th, sc->om, sc->fx, sc->fy, sc->tq, sc->rad, sc->mass,
                 sc->inert, sc->rest, sc->ai, sc->aj, sc->strength, sc->cut, sc->broken, sc->role, sc->li,
                 sc->lj, sc->ci, sc->cj, sc->cb, sc->blist, sc->c, sc->g, sc->kenv, sc->cenv, sc->ksurf,
                 sc->rel, sc->s.work, sc->d.work};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
}

/* The bonds dem.h broke in the last step, opened in the diffusion. */
static int crush_breaks(crush *sc) {
    int n = sc->s.n_broken < sc->s.broken_cap ? sc->s.n_broken : sc->s.broken_cap, opened = 0;
    if (cd_open_links(&sc->d, &sc->e, sc->blist, n, &opened) != CD_OK) return 1;
    sc->broken_total += opened;
    return 0;
}

static double crush_held(const crush *sc) {
    cd_stats st;
    return cd_get_stats(&sc->d, &st) == CD_OK ? st.held : NAN;
}

static void crush_hash(const crush *sc, det_hash *d) {
    size_t n = (size_t)sc->np, nl = (size_t)sc->nl, k;
    det_doubles(d, sc->x, n); det_doubles(d, sc->y, n); det_doubles(d, sc->vx, n); det_doubles(d, sc->vy, n);
    det_doubles(d, sc->th, n); det_doubles(d, sc->om, n);
    det_doubles(d, sc->fx, n); det_doubles(d, sc->fy, n); det_doubles(d, sc->tq, n);
    det_doubles(d, sc->rest, nl); det_doubles(d, sc->ai, nl); det_doubles(d, sc->aj, nl);
    det_bytes(d, sc->broken, nl);
    det_long(d, sc->s.c.n);
    for (k = 0; k < (size_t)sc->s.c.n; ++k) {
        det_long(d, sc->ci[k]); det_long(d, sc->cj[k]); det_long(d, sc->cb[k]); det_double(d, sc->cut[k]);
    }
    det_doubles(d, sc->wpx, 2); det_doubles(d, sc->wpy, 2); det_doubles(d, sc->wvx, 2); det_doubles(d, sc->wvy, 2);
    det_doubles(d, sc->wfx, 2); det_doubles(d, sc->wfy, 2);
    det_double(d, sc->s.t); det_long(d, sc->s.n_broken_total); det_long(d, sc->s.rebuilds);
    det_long(d, sc->s.n_touching); det_long(d, sc->broken_total);
    det_doubles(d, sc->c, n); det_doubles(d, sc->kenv, n); det_bytes(d, sc->role, n);
    det_doubles(d, sc->g, nl);
    det_double(d, sc->d.released); det_double(d, sc->d.rounding); det_double(d, sc->d.dt_max);
}

/* ---- the gas around it (crush_fluid.c's coupling) ------------------------------------ */

typedef struct fluid {
    int nx, ny;
    size_t ncell, cap;
    double dx, dt, xlo, ylo, rho0, rho_scale, fu, tu, e0, injected, ambient_removed;
    double *frac, *X, *Y, *R, *VX, *VY, *OM, *FX, *FY, *TQ, *ffx, *ffy, *ftq, *amount, *excess, *dm;
    unsigned char *type, *active;
    int *owner;
    long *cell;
    lbm_grid g;
    lbm_disks d;
} fluid;

static double fluid_cell_rho(const fluid *fl, size_t c) {
    lbm_real f[9];
    double r = 0;
    int i;
    if (lbm_populations(&fl->g, (long)c, f) != LBM_OK) return NAN;
    for (i = 0; i < 9; ++i) r += f[i];
    return r;
}

/* sum over fluid-like cells of rho - rho0 (the background taken off cell by cell) */
static double fluid_excess(const fluid *fl) {
    double e = 0;
    size_t c;
    for (c = 0; c < fl->ncell; ++c)
        if (fl->type[c] != LBM_SOLID) e += fluid_cell_rho(fl, c) - fl->rho0;
    return e;
}

/* cells beyond a plate line are solid; a cell a plate covers hands its excess inward */
static int fluid_plates(fluid *fl, double y_lo, double y_hi) {
    int i, j;
    for (j = 0; j < fl->ny; ++j) {
        double yc = fl->ylo + j * fl->dx;
        int solid = j == 0 || j == fl->ny - 1 || yc < y_lo || yc > y_hi;
        for (i = 0; i < fl->nx; ++i) {
            size_t c = (size_t)i + (size_t)fl->nx * (size_t)j;
            if (solid && fl->type[c] != LBM_SOLID) {
                int jn = yc < 0.5 * (y_lo + y_hi) ? j + 1 : j - 1;
                long cn = (long)i + (long)fl->nx * jn;
                if (lbm_cover_cell(&fl->g, fl->type, (long)c, cn, fl->rho0) != LBM_OK) return 1;
                fl->ambient_removed += fl->rho0;
            }
        }
    }
    return 0;
}

static int fluid_map(fluid *fl, const crush *sc) {
    int i;
    for (i = 0; i < sc->np; ++i) {
        fl->X[i] = (sc->x[i] - fl->xlo) / fl->dx;
        fl->Y[i] = (sc->y[i] - fl->ylo) / fl->dx;
        fl->R[i] = sc->rad[i] / fl->dx;
        fl->VX[i] = lbm_to_lattice_velocity(sc->vx[i], fl->dx, fl->dt);
        fl->VY[i] = lbm_to_lattice_velocity(sc->vy[i], fl->dx, fl->dt);
        fl->OM[i] = sc->om[i] * fl->dt;
    }
    return lbm_psm_map(&fl->g, &fl->d, fl->type, fl->frac, fl->owner) != LBM_OK;
}

static int fluid_build(fluid *fl, const crush *sc) {
    const double nu = 24, rho_gas = 1e-3;
    double mu;
    int i, j, fail = 0;
    size_t np = (size_t)sc->np;
    memset(fl, 0, sizeof *fl);
    fl->dx = FLUID_DX;
    fl->dt = sc->dt;
    fl->rho0 = 1;
    fl->rho_scale = 0.1;
    fl->xlo = -FLUID_MARGIN;
    fl->nx = (int)floor((sc->width + 2 * FLUID_MARGIN) / fl->dx + 0.5) + 1;
    fl->ylo = -0.5 * fl->dx;
    fl->ny = (int)ceil(sc->h0 / fl->dx) + 2;
    mu = rho_gas * fl->dx * fl->dx;
    fl->fu = mu * fl->dx / (fl->dt * fl->dt);
    fl->tu = fl->fu * fl->dx;
    fl->ncell = lbm_cells(fl->nx, fl->ny);
    if (fl->ncell == 0) return 1;
    fl->g = lbm_default_grid();
    fl->g.work_bytes = lbm_work_bytes(fl->nx, fl->ny);
    fl->g.work = det_calloc(fl->g.work_bytes, 1, &fail);
#define A(p, cnt, T) (p) = (T *)det_calloc((cnt), sizeof(T), &fail)
    A(fl->frac, fl->ncell, double); A(fl->type, fl->ncell, unsigned char); A(fl->owner, fl->ncell, int);
    A(fl->X, np, double); A(fl->Y, np, double); A(fl->R, np, double); A(fl->VX, np, double);
    A(fl->VY, np, double); A(fl->OM, np, double); A(fl->FX, np, double); A(fl->FY, np, double);
    A(fl->TQ, np, double); A(fl->ffx, np, double); A(fl->ffy, np, double); A(fl->ftq, np, double);
    A(fl->amount, np, double); A(fl->excess, np, double); A(fl->active, np, unsigned char);
#undef A
    if (fail || lbm_attach(&fl->g, fl->nx, fl->ny, fl->type) != LBM_OK) return 1;
    fl->g.collision = LBM_TRT;
    fl->g.tau = lbm_tau_from_nu(nu, fl->dx, fl->dt);
    fl->g.left.kind = LBM_EDGE_PRESSURE; fl->g.left.rho = fl->rho0;
    fl->g.right.kind = LBM_EDGE_PRESSURE; fl->g.right.rho = fl->rho0;
    fl->d = lbm_default_disks();
    fl->d.n = sc->np; fl->d.x = fl->X; fl->d.y = fl->Y; fl->d.r = fl->R;
    fl->d.vx = fl->VX; fl->d.vy = fl->VY; fl->d.omega = fl->OM;
    fl->d.fx = fl->FX; fl->d.fy = fl->FY; fl->d.torque = fl->TQ;
    for (j = 0; j < fl->ny; ++j) {
        double yc = fl->ylo + j * fl->dx;
        int solid = j == 0 || j == fl->ny - 1 || yc < sc->wpy[0] || yc > sc->wpy[1];
        for (i = 0; i < fl->nx; ++i) fl->type[(size_t)i + (size_t)fl->nx * (size_t)j] = solid ? LBM_SOLID : LBM_FLUID;
    }
    if (fluid_map(fl, sc)) return 1;
    fl->cap = lbm_release_capacity(&fl->g, &fl->d, 1);
    fl->cell = (long *)det_calloc(fl->cap, sizeof(long), &fail);
    fl->dm = (double *)det_calloc(fl->cap, sizeof(double), &fail);
    if (fail || fl->cap == 0 || lbm_init_uniform(&fl->g, fl->rho0, 0, 0) != LBM_OK || lbm_check(&fl->g, NULL) != LBM_OK)
        return 1;
    fl->e0 = fluid_excess(fl);
    return 0;
}

static void fluid_free(fluid *fl) {
    void *v[] = {fl->g.work, fl->frac, fl->type, fl->owner, fl->X, fl->Y, fl->R, fl->VX, fl->VY, fl->OM, fl->FX,
                 fl->FY, fl->TQ, fl->ffx, fl->ffy, fl->ftq, fl->amount, fl->excess, fl->active, fl->cell, fl->dm};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
}

/* c_env of the exposed particles from the gas next to them */
static int fluid_cenv(fluid *fl, crush *sc) {
    int i;
    for (i = 0; i < sc->np; ++i) fl->active[i] = sc->role[i] == CD_EXPOSED;
    if (lbm_sample(&fl->g, &fl->d, 1, fl->rho0, fl->active, fl->excess) != LBM_OK) return 1;
    for (i = 0; i < sc->np; ++i) sc->cenv[i] = fl->excess[i] / fl->rho_scale;
    return 0;
}

/* each exposed particle's release of the last diffusion step into the gas around it */
static int fluid_sources(fluid *fl, const crush *sc) {
    double conv = fl->rho_scale / (fl->dx * fl->dx), before = fl->g.added;
    int i;
    for (i = 0; i < sc->np; ++i) fl->amount[i] = sc->role[i] == CD_EXPOSED && sc->kenv[i] > 0 ? sc->rel[i] * conv : 0;
    if (lbm_release(&fl->g, &fl->d, 1, fl->amount, fl->cell, fl->dm, fl->cap) != LBM_OK) return 1;
    fl->injected += (fl->g.added - before) / conv;
    return 0;
}

static int fluid_step(fluid *fl, const crush *sc) {
    int i;
    if (fluid_plates(fl, sc->wpy[0], sc->wpy[1]) || fluid_map(fl, sc) || lbm_step(&fl->g) != LBM_OK) return 1;
    for (i = 0; i < sc->np; ++i) {
        fl->ffx[i] = fl->FX[i] * fl->fu;
        fl->ffy[i] = fl->FY[i] * fl->fu;
        fl->ftq[i] = fl->TQ[i] * fl->tu;
    }
    return 0;
}

static void fluid_hash(const fluid *fl, const crush *sc, det_hash *d) {
    size_t np = (size_t)sc->np;
    int i;
    for (i = 0; i < 9; ++i) { /* population i of every cell, then the next i */
        size_t c;
        for (c = 0; c < fl->ncell; ++c) {
            lbm_real f[9] = {0};
            lbm_populations(&fl->g, (long)c, f);
            det_doubles(d, &f[i], 1);
        }
    }
    det_bytes(d, fl->type, fl->ncell);
    det_doubles(d, fl->frac, fl->ncell);
    det_ints(d, fl->owner, fl->ncell);
    det_doubles(d, fl->g.outflow, 2); det_doubles(d, fl->g.outflow_y, 2);
    det_double(d, fl->g.added); det_double(d, fl->g.removed); det_doubles(d, fl->g.wall_force, 2);
    det_long(d, fl->g.steps);
    det_doubles(d, fl->ffx, np); det_doubles(d, fl->ffy, np); det_doubles(d, fl->ftq, np);
    det_doubles(d, sc->cenv, np); det_doubles(d, sc->rel, np);
    det_double(d, fl->injected); det_double(d, fl->ambient_removed);
}

/* ---- the runs ---------------------------------------------------------------------- */

typedef struct run_out {
    uint64_t hash;
    int ok, broken;
    double released, budget, in_fluid, out;
    long steps;
} run_out;

static run_out run_crush(void) {
    crush sc;
    run_out r;
    det_hash d = {0xcbf29ce484222325ULL};
    long k;
    memset(&r, 0, sizeof r);
    r.ok = crush_build(&sc) == 0;
    for (k = 0; r.ok && k < sc.steps; ++k)
        r.ok = dem_step(&sc.s, sc.dt) == DEM_OK && crush_breaks(&sc) == 0 && cd_advance(&sc.d, CD_EULER, sc.dt) == CD_OK;
    if (r.ok) {
        crush_hash(&sc, &d);
        r.hash = d.h;
        r.broken = sc.broken_total;
        r.released = sc.d.released / sc.held0;
        r.budget = fabs(crush_held(&sc) + sc.d.released - sc.held0) / sc.held0;
        r.steps = k;
    }
    crush_free(&sc);
    return r;
}

static run_out run_fluid(void) {
    crush sc;
    fluid fl;
    run_out r;
    det_hash d = {0xcbf29ce484222325ULL};
    long k;
    memset(&r, 0, sizeof r);
    memset(&fl, 0, sizeof fl);
    r.ok = crush_build(&sc) == 0 && fluid_build(&fl, &sc) == 0;
    if (r.ok) {
        sc.s.p.fx_ext = fl.ffx; sc.s.p.fy_ext = fl.ffy; sc.s.p.torque_ext = fl.ftq;
        sc.d.p.released_each = sc.rel;
        r.ok = fluid_cenv(&fl, &sc) == 0;
    }
    /* crush_fluid.c's order: diffusion, its releases into the gas, the mechanics, the
       breaks, the lattice step, c_env from the gas */
    for (k = 0; r.ok && k < sc.steps; ++k) {
        memset(sc.rel, 0, sizeof(double) * (size_t)sc.np);
        r.ok = cd_advance(&sc.d, CD_EULER, sc.dt) == CD_OK && fluid_sources(&fl, &sc) == 0 &&
               dem_step(&sc.s, sc.dt) == DEM_OK && crush_breaks(&sc) == 0 && fluid_step(&fl, &sc) == 0 &&
               fluid_cenv(&fl, &sc) == 0;
    }
    if (r.ok) {
        double in_fluid = (fluid_excess(&fl) - fl.e0) * fl.dx * fl.dx / fl.rho_scale;
        double out = (fl.g.outflow[0] + fl.g.outflow[1]) * fl.dx * fl.dx / fl.rho_scale;
        crush_hash(&sc, &d);
        fluid_hash(&fl, &sc, &d);
        r.hash = d.h;
        r.broken = sc.broken_total;
        r.released = sc.d.released / sc.held0;
        r.in_fluid = in_fluid / sc.held0;
        r.out = out / sc.held0;
        r.budget = fabs(crush_held(&sc) + in_fluid + out - sc.held0) / sc.held0;
        r.steps = k;
    }
    fluid_free(&fl);
    crush_free(&sc);
    return r;
}

static void check_scene(const char *name, run_out (*run)(void), uint64_t stored, int fluid) {
    run_out a = run(), b;
    CHECK(a.ok, "%s: the scene builds and every call of its run succeeds", name);
    if (!a.ok) return;
    printf("%s: %ld steps, %d bonds broken, released %.6f of the initial amount", name, a.steps, a.broken, a.released);
    if (fluid) printf(" (in the gas %.6f, out through the edges %.6f)", a.in_fluid, a.out);
    printf(", budget %.2e; hash 0x%016llx\n", a.budget, (unsigned long long)a.hash);
    CHECK(a.broken > 0, "%s: bonds break (%d)", name, a.broken);
    CHECK(a.released > 0, "%s: gas leaves the particles (%g)", name, a.released);
    if (fluid) CHECK(a.in_fluid > 0, "%s: gas in the lattice (%g)", name, a.in_fluid);
    CHECK(a.budget <= 1e-10, "%s: amount budget closes (%.3g)", name, a.budget);
    CHECK(a.hash == stored,
          "%s: state hash 0x%016llx, stored 0x%016llx (a deliberate change: see the comment at the top)", name,
          (unsigned long long)a.hash, (unsigned long long)stored);
    b = run();
    CHECK(b.ok && b.hash == a.hash, "%s: the same hash from a second run in this process (0x%016llx, 0x%016llx)", name,
          (unsigned long long)a.hash, (unsigned long long)b.hash);
}

static void test_crush(void) { check_scene("crush", run_crush, CRUSH_HASH, 0); }
static void test_fluid(void) { check_scene("fluid", run_fluid, FLUID_HASH, 1); }

int main(void) {
    RUN(test_crush);
    RUN(test_fluid);
    return check_summary();
}
