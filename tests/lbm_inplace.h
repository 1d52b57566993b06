/* lbm_inplace.h - the in-place step (lbm.h) against the two-grid step it replaced
   (tests/lbm_ref.h), bit for bit, on scenes that use every feature; included by
   test_lbm.c (double), test_lbm_float.c (float) and test_lbm_omp.c (built with
   -fopenmp).

   Each scene runs two copies of the grid under test and the reference side by side
   for a dozen steps (so after odd and even step counts, the two layouts of the
   storage), with the same calls between steps applied to all three. After every step
   the statuses must agree and every population of every cell (lbm_populations),
   every budget (outflow, outflow_y, added, removed, wall_force), the step count and
   every disk's force and torque must be equal to the last bit. With OpenMP the second
   copy steps with 2 threads, the first with 1. The scenes: periodic boxes without
   cell types (BGK; TRT with a force), a channel with resting walls and an obstacle,
   labelled moving walls (with a wall velocity 1e30 once and NaN once: refused), Zou-He
   velocity (profile) and pressure edges on x, pressure and open outflow on x, the
   same kinds on y, porous cells (per-cell and uniform drag), moving partially
   saturated disks (mapped every step, one across the periodic edge, beside a wall)
   with sources, lbm_release and lbm_sample compared on both layouts and
   lbm_cover_cell in both, cell types edited by hand between steps and edges switched
   between periodic and open, 1 and 2 cells wide periodic boxes, and failing steps
   (NaN, a negative density, an overflowing population, an unknown cell type, a bad
   edge profile) in both layouts, and a valid state with a negative population (the
   step is first tried in full). Then the map and the neighbourhoods (ip_maps): on grids
   periodic or open on each axis, with solid and porous cells, 96 disks (random, radius
   0, larger than the grid's height, whole periods away, reaches ending on a cell
   edge, across the edges), lbm_psm_map (1 and 2 threads), lbm_sample and lbm_release
   equal to whole-box scans of every disk's box (tests/lbm_ref.h), bit for bit. */
#ifndef LBM_INPLACE_H
#define LBM_INPLACE_H

#include "lbm_ref.h"

#ifdef _OPENMP
#include <omp.h>
#define IP_THREADS(n) omp_set_num_threads(n)
#else
#define IP_THREADS(n) ((void)0)
#endif

#define IP_ND 4

typedef struct ip_twin {
    lbm_grid g;
    unsigned char *type;
    lbm_real *frac;
    int *owner;
    lbm_disks d;
    lbm_real fx[IP_ND], fy[IP_ND], tq[IP_ND];
} ip_twin;

typedef struct ip_scene {
    const char *name;
    int nx, ny, nd, steps, with_type, fails;
    ip_twin t[2];
    ref_grid r;
    lbm_real *sigma, *prof;
    int *label;
    lbm_real lux[2], luy[2];
    lbm_real X[IP_ND], Y[IP_ND], R[IP_ND], VX[IP_ND], VY[IP_ND], OM[IP_ND];
    void (*between)(struct ip_scene *sc, int step);
} ip_scene;

static void ip_make(ip_scene *sc, const char *name, int nx, int ny, int with_type) {
    size_t n = lbm_cells(nx, ny);
    int k;
    memset(sc, 0, sizeof *sc);
    sc->name = name;
    sc->nx = nx;
    sc->ny = ny;
    sc->with_type = with_type;
    sc->steps = 12;
    sc->sigma = (lbm_real *)calloc(n, sizeof(lbm_real));
    sc->prof = (lbm_real *)calloc((size_t)(nx > ny ? nx : ny), sizeof(lbm_real));
    sc->label = (int *)malloc(n * sizeof(int));
    for (k = 0; k < (int)n; ++k) sc->label[k] = -1;
    for (k = 0; k < 2; ++k) {
        ip_twin *t = &sc->t[k];
        t->type = with_type ? (unsigned char *)calloc(n, 1) : NULL;
        t->frac = (lbm_real *)calloc(n, sizeof(lbm_real));
        t->owner = (int *)calloc(n, sizeof(int));
        t->g = lbm_default_grid();
        t->g.work_bytes = lbm_work_bytes(nx, ny);
        t->g.work = malloc(t->g.work_bytes);
        memset(t->g.work, 0xA5, t->g.work_bytes); /* nothing may depend on the block's old bytes */
        lbm_attach(&t->g, nx, ny, t->type);
        t->d = lbm_default_disks();
        t->d.x = sc->X;
        t->d.y = sc->Y;
        t->d.r = sc->R;
        t->d.vx = sc->VX;
        t->d.vy = sc->VY;
        t->d.omega = sc->OM;
        t->d.fx = t->fx;
        t->d.fy = t->fy;
        t->d.torque = t->tq;
    }
}
static void ip_free(ip_scene *sc) {
    int k;
    for (k = 0; k < 2; ++k) {
        free(sc->t[k].g.work);
        free(sc->t[k].type);
        free(sc->t[k].frac);
        free(sc->t[k].owner);
    }
    free(sc->sigma);
    free(sc->prof);
    free(sc->label);
    ref_free(&sc->r);
}
/* the second copy takes the first's parameters and cell types */
static void ip_copy_params(ip_scene *sc) {
    lbm_grid *a = &sc->t[0].g, *b = &sc->t[1].g;
    b->collision = a->collision;
    b->tau = a->tau;
    b->magic = a->magic;
    b->force[0] = a->force[0];
    b->force[1] = a->force[1];
    b->u_wall[0] = a->u_wall[0];
    b->u_wall[1] = a->u_wall[1];
    b->rho_wall = a->rho_wall;
    b->left = a->left;
    b->right = a->right;
    b->bottom = a->bottom;
    b->top = a->top;
    b->obstacle = a->obstacle;
    b->n_obstacles = a->n_obstacles;
    b->obstacle_ux = a->obstacle_ux;
    b->obstacle_uy = a->obstacle_uy;
    b->sigma = a->sigma;
    b->sigma_all = a->sigma_all;
    if (sc->with_type) memcpy(sc->t[1].type, sc->t[0].type, lbm_cells(sc->nx, sc->ny));
}
/* both copies from rho, ux, uy (a wave and a perturbation), then the reference */
static void ip_start(ip_scene *sc, double u0, double v0) {
    size_t n = lbm_cells(sc->nx, sc->ny), c;
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real)), *ux = (lbm_real *)malloc(n * sizeof(lbm_real)),
             *uy = (lbm_real *)malloc(n * sizeof(lbm_real));
    int k;
    for (c = 0; c < n; ++c) {
        double x = (double)(c % (size_t)sc->nx), y = (double)(c / (size_t)sc->nx);
        rho[c] = (lbm_real)(1 + 0.01 * sin(0.7 * x + 1.3 * y) + 0.003 * cos(2.1 * x));
        ux[c] = (lbm_real)(u0 + 0.02 * sin(6.283185307179586 * y / sc->ny) + 0.004 * cos(1.7 * x + 0.3 * y));
        uy[c] = (lbm_real)(v0 + 0.01 * cos(6.283185307179586 * x / sc->nx) - 0.003 * sin(0.9 * y));
    }
    ip_copy_params(sc);
    for (k = 0; k < 2; ++k) lbm_init_equilibrium(&sc->t[k].g, rho, ux, uy);
    sc->r = ref_make(&sc->t[0].g, IP_ND);
    free(rho);
    free(ux);
    free(uy);
}

/* everything the step leaves behind, copy k against the reference, to the last bit */
static int ip_same(const ip_scene *sc, int k) {
    const ip_twin *t = &sc->t[k];
    const ref_grid *r = &sc->r;
    size_t n = lbm_cells(sc->nx, sc->ny), c;
    int i;
    for (c = 0; c < n; ++c) {
        lbm_real f[9], e[9];
        lbm_populations(&t->g, (long)c, f);
        for (i = 0; i < 9; ++i) e[i] = r->f[i][c];
        if (memcmp(f, e, sizeof f)) return 0;
    }
    return memcmp(t->g.outflow, r->outflow, sizeof r->outflow) == 0 &&
           memcmp(t->g.outflow_y, r->outflow_y, sizeof r->outflow_y) == 0 &&
           memcmp(t->g.wall_force, r->wall_force, sizeof r->wall_force) == 0 &&
           memcmp(&t->g.added, &r->added, sizeof r->added) == 0 &&
           memcmp(&t->g.removed, &r->removed, sizeof r->removed) == 0 && t->g.steps == r->steps &&
           memcmp(t->fx, r->dfx, (size_t)sc->nd * sizeof(lbm_real)) == 0 &&
           memcmp(t->fy, r->dfy, (size_t)sc->nd * sizeof(lbm_real)) == 0 &&
           memcmp(t->tq, r->dtq, (size_t)sc->nd * sizeof(lbm_real)) == 0;
}

static void ip_run(ip_scene *sc) {
    int s, k, st[3], agree = 1, same = 1, failed = 0, first = -1;
    for (s = 0; s < sc->steps; ++s) {
        if (sc->between) sc->between(sc, s);
        for (k = 0; k < 2; ++k) {
            IP_THREADS(k + 1);
            st[k] = lbm_step(&sc->t[k].g);
        }
        IP_THREADS(1);
        ref_sync(&sc->r, &sc->t[0].g);
        st[2] = ref_step(&sc->r);
        if (st[0] != st[2] || st[1] != st[2]) agree = 0;
        if (!ip_same(sc, 0) || !ip_same(sc, 1)) {
            if (same) first = s;
            same = 0;
        }
        failed += st[2] != LBM_OK;
    }
    CHECK(agree, "%s: the statuses of the in-place and the two-grid step agree", sc->name);
    CHECK(same, "%s: the state after step %d differs from the two-grid step's", sc->name, first);
    CHECK(failed == sc->fails, "%s: %d failed steps, %d meant", sc->name, failed, sc->fails);
    printf("  in place = two-grid, bit for bit, after each of %d steps (%d refused): %s\n", sc->steps, failed, sc->name);
}

/* ---- what happens between steps, to both copies and the reference ----------------- */

static void ip_add_mass(ip_scene *sc, int n, const long *cell, const lbm_real *dm) {
    int k, st = 0;
    for (k = 0; k < 2; ++k) st |= lbm_add_mass(&sc->t[k].g, n, cell, dm);
    CHECK(st == LBM_OK, "%s: lbm_add_mass", sc->name);
    ref_add_mass(&sc->r, n, cell, dm);
}
static void ip_set_pop(ip_scene *sc, size_t c, int i, lbm_real v) {
    int k;
    for (k = 0; k < 2; ++k) {
        lbm_real f[9];
        lbm_populations(&sc->t[k].g, (long)c, f);
        f[i] = v;
        lbm_set_populations(&sc->t[k].g, (long)c, f);
    }
    sc->r.f[i][c] = v;
}
static void ip_set_type(ip_scene *sc, size_t c, unsigned char t) {
    sc->t[0].type[c] = sc->t[1].type[c] = t;
}
static void ip_map(ip_scene *sc) {
    int k, st = 0;
    for (k = 0; k < 2; ++k) {
        sc->t[k].d.n = sc->nd;
        st |= lbm_psm_map(&sc->t[k].g, &sc->t[k].d, sc->t[k].type, sc->t[k].frac, sc->t[k].owner);
    }
    CHECK(st == LBM_OK, "%s: lbm_psm_map", sc->name);
}
static void ip_cover(ip_scene *sc, long cell, long to, lbm_real drop) {
    int k, st = 0;
    for (k = 0; k < 2; ++k) st |= lbm_cover_cell(&sc->t[k].g, sc->t[k].type, cell, to, drop);
    CHECK(st == LBM_OK, "%s: lbm_cover_cell", sc->name);
    ref_cover_cell(&sc->r, cell, to, drop);
}
/* lbm_release and lbm_sample on both copies and on a grid in the natural layout made
   from the reference's state: they must agree to the bit; the reference then takes the
   natural grid's populations (what lbm_release added) */
static void ip_release_sample(ip_scene *sc, const lbm_real *amount) {
    size_t n = lbm_cells(sc->nx, sc->ny), c, cap = lbm_release_capacity(&sc->t[0].g, &sc->t[0].d, 1);
    lbm_grid h = lbm_default_grid();
    lbm_real ex[3][IP_ND], *dm = (lbm_real *)malloc(cap * sizeof(lbm_real));
    long *cell = (long *)malloc(cap * sizeof(long));
    int k, i, st = 0, same = 1;
    h.work_bytes = lbm_work_bytes(sc->nx, sc->ny);
    h.work = malloc(h.work_bytes);
    lbm_attach(&h, sc->nx, sc->ny, sc->t[0].type);
    h.left = sc->t[0].g.left;
    h.right = sc->t[0].g.right;
    h.bottom = sc->t[0].g.bottom;
    h.top = sc->t[0].g.top;
    h.psm_frac = sc->t[0].frac;
    h.psm_owner = sc->t[0].owner;
    h.disks = &sc->t[0].d;
    lbm_init_uniform(&h, 1, 0, 0);
    for (c = 0; c < n; ++c) {
        lbm_real f[9];
        for (i = 0; i < 9; ++i) f[i] = sc->r.f[i][c];
        lbm_set_populations(&h, (long)c, f);
    }
    h.added = sc->r.added;
    for (k = 0; k < 2; ++k) st |= lbm_sample(&sc->t[k].g, &sc->t[k].d, 1, 1, NULL, ex[k]);
    st |= lbm_sample(&h, &sc->t[0].d, 1, 1, NULL, ex[2]);
    same &= memcmp(ex[0], ex[2], (size_t)sc->nd * sizeof(lbm_real)) == 0 &&
            memcmp(ex[1], ex[2], (size_t)sc->nd * sizeof(lbm_real)) == 0;
    for (k = 0; k < 2; ++k) st |= lbm_release(&sc->t[k].g, &sc->t[k].d, 1, amount, cell, dm, cap);
    st |= lbm_release(&h, &sc->t[0].d, 1, amount, cell, dm, cap);
    for (c = 0; c < n; ++c) {
        lbm_real f[9];
        lbm_populations(&h, (long)c, f);
        for (i = 0; i < 9; ++i) sc->r.f[i][c] = f[i];
    }
    sc->r.added = h.added;
    CHECK(st == LBM_OK && same, "%s: lbm_sample, lbm_release on the layout of the step (%s) and the natural one",
          sc->name, sc->t[0].g.store.odd ? "odd" : "even");
    free(h.work);
    free(dm);
    free(cell);
}

/* ---- the scenes --------------------------------------------------------------------- */

static void ip_box(int collision, double force, const char *name) {
    ip_scene sc;
    ip_make(&sc, name, 20, 14, 0);
    sc.t[0].g.collision = collision;
    sc.t[0].g.tau = (lbm_real)0.8;
    sc.t[0].g.force[0] = (lbm_real)force;
    sc.t[0].g.force[1] = (lbm_real)(-0.5 * force);
    ip_start(&sc, 0.03, 0.01);
    ip_run(&sc);
    ip_free(&sc);
}

/* resting walls: rows y = 0 and ny - 1, a 3 x 2 block and a lone cell */
static void ip_channel(void) {
    ip_scene sc;
    int x, nx = 24, ny = 12;
    ip_make(&sc, "channel: resting walls, an obstacle, TRT, Guo force", nx, ny, 1);
    for (x = 0; x < nx; ++x) sc.t[0].type[x] = sc.t[0].type[x + nx * (ny - 1)] = LBM_SOLID;
    for (x = 6; x < 9; ++x) sc.t[0].type[x + nx * 4] = sc.t[0].type[x + nx * 5] = LBM_SOLID;
    sc.t[0].type[15 + nx * 7] = LBM_SOLID;
    sc.t[0].type[0 + nx * 3] = LBM_SOLID; /* at the periodic x edge */
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.7;
    sc.t[0].g.force[0] = (lbm_real)2e-5;
    ip_start(&sc, 0.02, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* labelled moving walls: bottom row label 0, top row label 1, two unlabelled moving
   cells (u_wall); label 0's velocity is 1e30 at step 7 (finite, but the cells beside
   the wall overflow: refused) and NaN at step 9 (refused), restored in between */
static void ip_moving_between(ip_scene *sc, int s) {
    sc->lux[0] = (lbm_real)(s == 7 ? 1e30 : s == 9 ? NAN : 0.03);
}
static void ip_moving(void) {
    ip_scene sc;
    int x, nx = 18, ny = 11;
    ip_make(&sc, "labelled moving walls, a wall velocity 1e30 once and NaN once", nx, ny, 1);
    for (x = 0; x < nx; ++x) {
        sc.t[0].type[x] = sc.t[0].type[x + nx * (ny - 1)] = LBM_MOVING_WALL;
        sc.label[x] = 0;
        sc.label[x + nx * (ny - 1)] = 1;
    }
    sc.t[0].type[9 + nx * 5] = sc.t[0].type[10 + nx * 5] = LBM_MOVING_WALL;
    sc.lux[0] = (lbm_real)0.03;
    sc.luy[0] = 0;
    sc.lux[1] = (lbm_real)-0.02;
    sc.luy[1] = (lbm_real)0.001;
    sc.t[0].g.obstacle = sc.label;
    sc.t[0].g.n_obstacles = 2;
    sc.t[0].g.obstacle_ux = sc.lux;
    sc.t[0].g.obstacle_uy = sc.luy;
    sc.t[0].g.u_wall[0] = (lbm_real)0.01;
    sc.t[0].g.u_wall[1] = (lbm_real)-0.005;
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.9;
    sc.between = ip_moving_between;
    sc.fails = 2;
    ip_start(&sc, 0, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* x edges: Zou-He velocity with a profile left, pressure right (or pressure left, open
   outflow right, with a force), walls at y = 0 and ny - 1, a solid cell at each edge;
   the profile gets an entry 1.5 at step 5 (refused) */
static void ip_xedge_between(ip_scene *sc, int s) {
    if (sc->t[0].g.left.kind == LBM_EDGE_VELOCITY) sc->prof[4] = (lbm_real)(s == 5 ? 1.5 : 0.04);
}
static void ip_xedges(int outflow) {
    ip_scene sc;
    int x, y, nx = 22, ny = 10;
    ip_make(&sc, outflow ? "x edges: pressure in, open outflow out, force, BGK"
                         : "x edges: Zou-He velocity (profile) in, pressure out, TRT", nx, ny, 1);
    for (x = 0; x < nx; ++x) sc.t[0].type[x] = sc.t[0].type[x + nx * (ny - 1)] = LBM_SOLID;
    sc.t[0].type[0 + nx * 6] = LBM_SOLID;
    sc.t[0].type[(nx - 1) + nx * 3] = LBM_SOLID;
    sc.t[0].type[(nx - 2) + nx * 5] = LBM_SOLID;
    sc.t[0].type[1 + nx * 2] = LBM_SOLID;
    for (y = 0; y < ny; ++y) sc.prof[y] = (lbm_real)(0.04 * (y > 0 && y < ny - 1 ? 1 : 0));
    if (outflow) {
        sc.t[0].g.left.kind = LBM_EDGE_PRESSURE;
        sc.t[0].g.left.rho = (lbm_real)1.002;
        sc.t[0].g.right.kind = LBM_EDGE_OUTFLOW;
        sc.t[0].g.force[0] = (lbm_real)1e-5;
        sc.t[0].g.collision = LBM_BGK;
    } else {
        sc.t[0].g.left.kind = LBM_EDGE_VELOCITY;
        sc.t[0].g.left.ux_profile = sc.prof;
        sc.t[0].g.left.uy = (lbm_real)0.002;
        sc.t[0].g.right.kind = LBM_EDGE_PRESSURE;
        sc.t[0].g.right.rho = (lbm_real)0.999;
        sc.t[0].g.collision = LBM_TRT;
        sc.between = ip_xedge_between;
        sc.fails = 1;
    }
    sc.t[0].g.tau = (lbm_real)0.75;
    ip_start(&sc, 0.03, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* the same kinds on y (columns x = 0 and nx - 1 solid) */
static void ip_yedges(int outflow) {
    ip_scene sc;
    int x, y, nx = 9, ny = 20;
    ip_make(&sc, outflow ? "y edges: pressure in, open outflow out, force"
                         : "y edges: Zou-He velocity (profile) in, pressure out", nx, ny, 1);
    for (y = 0; y < ny; ++y) sc.t[0].type[nx * y] = sc.t[0].type[(nx - 1) + nx * y] = LBM_SOLID;
    sc.t[0].type[3 + nx * (ny - 1)] = LBM_SOLID;
    sc.t[0].type[5 + nx * 1] = LBM_SOLID;
    for (x = 0; x < nx; ++x) sc.prof[x] = (lbm_real)(0.03 * (x > 0 && x < nx - 1 ? 1 : 0));
    if (outflow) {
        sc.t[0].g.bottom.kind = LBM_EDGE_PRESSURE;
        sc.t[0].g.bottom.rho = (lbm_real)1.002;
        sc.t[0].g.top.kind = LBM_EDGE_OUTFLOW;
        sc.t[0].g.force[1] = (lbm_real)1e-5;
    } else {
        sc.t[0].g.bottom.kind = LBM_EDGE_VELOCITY;
        sc.t[0].g.bottom.uy_profile = sc.prof;
        sc.t[0].g.bottom.ux = (lbm_real)-0.001;
        sc.t[0].g.top.kind = LBM_EDGE_PRESSURE;
        sc.t[0].g.top.rho = 1;
    }
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.85;
    ip_start(&sc, 0, 0.02);
    ip_run(&sc);
    ip_free(&sc);
}

/* porous cells: a per-cell drag in a band, a uniform drag (sigma_all) in a second run */
static void ip_porous(int uniform) {
    ip_scene sc;
    int x, y, nx = 16, ny = 12;
    ip_make(&sc, uniform ? "porous cells, uniform drag, solid walls" : "porous cells, per-cell drag, force", nx, ny, 1);
    for (y = 3; y < 8; ++y)
        for (x = 0; x < nx; ++x) {
            sc.t[0].type[x + nx * y] = LBM_POROUS;
            sc.sigma[x + nx * y] = (lbm_real)(0.05 + 0.1 * x / nx);
        }
    if (uniform) {
        for (x = 0; x < nx; ++x) sc.t[0].type[x] = LBM_SOLID;
        sc.t[0].g.sigma_all = (lbm_real)0.3;
    } else {
        sc.t[0].g.sigma = sc.sigma;
        sc.t[0].g.force[0] = (lbm_real)3e-5;
    }
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.7;
    ip_start(&sc, 0.01, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* moving partially saturated disks, mapped before every step; sources, lbm_release and
   lbm_sample, lbm_cover_cell (at steps 4 and 7: both layouts) */
static void ip_psm_between(ip_scene *sc, int s) {
    int q;
    long cell[3];
    lbm_real dm[3], amount[IP_ND];
    for (q = 0; q < sc->nd; ++q) {
        sc->X[q] = (lbm_real)(sc->X[q] + 0.37 * sc->VX[q] * 10);
        sc->Y[q] = (lbm_real)(sc->Y[q] + 0.37 * sc->VY[q] * 10);
        amount[q] = (lbm_real)(q == 2 ? 0 : 1e-3 * (q + 1) * (s % 3 == 1 ? -1 : 1));
    }
    ip_map(sc);
    cell[0] = 3 + (long)sc->nx * 8;
    cell[1] = 3 + (long)sc->nx * 8;
    cell[2] = 17 + (long)sc->nx * 12;
    dm[0] = (lbm_real)2e-3;
    dm[1] = (lbm_real)-5e-4;
    dm[2] = (lbm_real)1e-3;
    if (s % 2 == 0) ip_add_mass(sc, 3, cell, dm);
    if (s == 3 || s == 6) ip_release_sample(sc, amount);
    if (s == 4 || s == 7) ip_cover(sc, (long)(s + (long)sc->nx * 1), (long)(s + (long)sc->nx * 2), 1);
}
static void ip_psm(void) {
    ip_scene sc;
    int x, nx = 26, ny = 18;
    ip_make(&sc, "moving partially saturated disks, sources, release, sample, a wall row rising", nx, ny, 1);
    for (x = 0; x < nx; ++x) sc.t[0].type[x] = LBM_SOLID;
    sc.nd = 4;
    sc.X[0] = (lbm_real)6.3;  sc.Y[0] = (lbm_real)7.2;  sc.R[0] = (lbm_real)2.6; sc.VX[0] = (lbm_real)0.02; sc.VY[0] = (lbm_real)0.004; sc.OM[0] = (lbm_real)0.003;
    sc.X[1] = (lbm_real)24.6; sc.Y[1] = (lbm_real)9.1;  sc.R[1] = (lbm_real)3.1; sc.VX[1] = (lbm_real)0.03; sc.VY[1] = (lbm_real)-0.01; sc.OM[1] = (lbm_real)-0.002;
    sc.X[2] = (lbm_real)14.2; sc.Y[2] = (lbm_real)3.0;  sc.R[2] = (lbm_real)2.2; sc.VX[2] = 0; sc.VY[2] = 0; sc.OM[2] = (lbm_real)0.01;
    sc.X[3] = (lbm_real)15.0; sc.Y[3] = (lbm_real)13.5; sc.R[3] = (lbm_real)4.0; sc.VX[3] = (lbm_real)-0.01; sc.VY[3] = (lbm_real)0.02; sc.OM[3] = 0;
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.95;
    sc.t[0].g.force[1] = (lbm_real)-1e-5;
    ip_copy_params(&sc);
    ip_map(&sc);
    sc.between = ip_psm_between;
    sc.steps = 13;
    ip_start(&sc, 0.01, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* cell types edited by hand between steps (fluid <-> solid, fluid -> porous, a cell
   walled in by solid cells made fluid with no mass: refused), and the x edges switched
   from periodic to pressure and back, in both layouts */
static void ip_edit_between(ip_scene *sc, int s) {
    int nx = sc->nx;
    if (s == 3) ip_set_type(sc, 5 + (size_t)nx * 4, LBM_SOLID);
    if (s == 4) ip_set_type(sc, 9 + (size_t)nx * 6, LBM_SOLID);
    if (s == 5) ip_set_type(sc, 5 + (size_t)nx * 4, LBM_FLUID);
    if (s == 6) ip_set_type(sc, 0 + (size_t)nx * 5, LBM_SOLID);
    if (s == 7) {
        ip_set_type(sc, 9 + (size_t)nx * 6, LBM_POROUS);
        ip_set_type(sc, 10 + (size_t)nx * 6, LBM_SOLID);
    }
    if (s == 9) ip_set_type(sc, 3 + (size_t)nx * 6, LBM_FLUID); /* walled in, no mass: refused */
    if (s == 10) ip_set_type(sc, 3 + (size_t)nx * 6, LBM_SOLID);
    if (s == 5 || s == 8) { /* into open x edges, in the odd layout and then in the even one */
        int k;
        for (k = 0; k < 2; ++k) {
            sc->t[k].g.left.kind = sc->t[k].g.right.kind = LBM_EDGE_PRESSURE;
            sc->t[k].g.left.rho = sc->t[k].g.right.rho = 1;
        }
    }
    if (s == 7 || s == 10) {
        int k;
        for (k = 0; k < 2; ++k) sc->t[k].g.left.kind = sc->t[k].g.right.kind = LBM_EDGE_PERIODIC;
    }
}
static void ip_edit(void) {
    ip_scene sc;
    int x, nx = 15, ny = 10;
    ip_make(&sc, "cell types edited by hand, x edges switched open and periodic", nx, ny, 1);
    for (x = 0; x < nx; ++x) sc.t[0].type[x] = sc.t[0].type[x + nx * (ny - 1)] = LBM_SOLID;
    sc.t[0].type[11 + nx * 3] = LBM_SOLID;
    for (x = 2; x < 5; ++x) sc.t[0].type[x + nx * 5] = sc.t[0].type[x + nx * 6] = sc.t[0].type[x + nx * 7] = LBM_SOLID;
    sc.t[0].g.sigma_all = (lbm_real)0.2;
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.8;
    sc.t[0].g.force[0] = (lbm_real)1e-5;
    sc.between = ip_edit_between;
    sc.fails = 1;
    ip_start(&sc, 0.02, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* periodic boxes 1 and 2 cells wide (a cell its own neighbour) */
static void ip_narrow(int nx, int ny) {
    ip_scene sc;
    ip_make(&sc, nx == 1 ? "a periodic box one cell wide" : "a periodic box two cells wide, a solid cell", nx, ny, 1);
    if (nx == 2) sc.t[0].type[1 + 2 * 2] = LBM_SOLID;
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.9;
    sc.t[0].g.force[1] = (lbm_real)1e-5;
    ip_start(&sc, 0.01, 0.01);
    ip_run(&sc);
    ip_free(&sc);
}

/* failing steps in both layouts, each leaving the state as it was: a NaN (step 3), a
   negative density (step 6), a population near the largest real (step 8), an unknown
   cell type (step 10); a valid state with a negative population (step 1) */
static void ip_fail_between(ip_scene *sc, int s) {
    size_t c = 7 + (size_t)sc->nx * 5, d = 12 + (size_t)sc->nx * 2;
    static lbm_real keep[9];
    int i;
    if (s == 1) ip_set_pop(sc, c, 6, (lbm_real)-2e-3);
    if (s == 3 || s == 6 || s == 8)
        for (i = 0; i < 9; ++i) keep[i] = sc->r.f[i][d];
    if (s == 3) ip_set_pop(sc, d, 2, (lbm_real)NAN);
    if (s == 6) ip_set_pop(sc, d, 0, -5);
    if (s == 8) ip_set_pop(sc, d, 1, (lbm_real)(sizeof(lbm_real) == sizeof(float) ? 3e38 : 1.7e308));
    if (s == 4 || s == 7 || s == 9)
        for (i = 0; i < 9; ++i) ip_set_pop(sc, d, i, keep[i]);
    if (s == 10) ip_set_type(sc, c, 9);
    if (s == 11) ip_set_type(sc, c, LBM_FLUID);
}
static void ip_fail(void) {
    ip_scene sc;
    int x, nx = 20, ny = 10;
    ip_make(&sc, "failing steps in both layouts; a negative population", nx, ny, 1);
    for (x = 0; x < nx; ++x) sc.t[0].type[x] = LBM_SOLID;
    sc.t[0].g.collision = LBM_TRT;
    sc.t[0].g.tau = (lbm_real)0.8;
    sc.between = ip_fail_between;
    sc.fails = 4;
    sc.steps = 13;
    ip_start(&sc, 0.02, 0);
    ip_run(&sc);
    ip_free(&sc);
}

/* ---- the map and the neighbourhoods against whole-box scans -------------------------- */

#define IP_MD 96

static double ip_rand(unsigned long *state) { /* uniform in [0, 1) */
    *state = *state * 6364136223846793005UL + 1442695040888963407UL;
    return (double)((*state >> 11) & ((1UL << 52) - 1)) / 4503599627370496.0;
}

/* IP_MD disks on an nx x ny grid: random ones over the grid and a border of 8 cells
   around it, and the awkward ones: radius 0, a disk larger than the grid, one whole
   periods away, reaches ending exactly on a cell edge (X +- (R + 1/2) an integer),
   centres on cell centres and cell edges, disks across the edges; with big, disk 1
   spans the grid's height (its box one period of a periodic y) and half its width */
static void ip_disks(int nx, int ny, unsigned long seed, int big, lbm_real *X, lbm_real *Y, lbm_real *R) {
    int q;
    for (q = 0; q < IP_MD; ++q) {
        X[q] = (lbm_real)(-8 + (nx + 16) * ip_rand(&seed));
        Y[q] = (lbm_real)(-8 + (ny + 16) * ip_rand(&seed));
        R[q] = (lbm_real)(6.5 * ip_rand(&seed) * ip_rand(&seed));
    }
    X[0] = 5; Y[0] = 6; R[0] = 0;
    if (big) {
        X[1] = (lbm_real)(0.5 * nx + 0.3); Y[1] = (lbm_real)(0.5 * ny); R[1] = (lbm_real)(0.5 * ny + 0.7);
    }
    X[2] = (lbm_real)(-3.0 * nx + 4.25); Y[2] = (lbm_real)(2.0 * ny + 3.5); R[2] = (lbm_real)2.2;
    X[3] = (lbm_real)10.25; Y[3] = (lbm_real)7.75; R[3] = (lbm_real)2.75;
    X[4] = 12; Y[4] = (lbm_real)(ny - 1); R[4] = (lbm_real)3.5;
    X[5] = (lbm_real)0.5; Y[5] = (lbm_real)0.5; R[5] = (lbm_real)4;
    X[6] = (lbm_real)(nx - 0.5); Y[6] = (lbm_real)(ny * 0.5); R[6] = (lbm_real)1.5;
    X[7] = 20; Y[7] = 9; R[7] = (lbm_real)0.5;
    X[8] = (lbm_real)(nx + 1.0); Y[8] = -1; R[8] = (lbm_real)3.25;
}

/* One grid under test (x and y periodic or not): lbm_psm_map against ref_psm_map
   (with 1 and 2 threads under OpenMP), twice (the second map undoes the first's
   partial cells); then lbm_sample against ref_sample and lbm_release against
   lbm_add_mass of ref_release_list's sources (a source list one entry short refused,
   the grid untouched), every array and population to the last bit. */
static void ip_maps_case(int xp, int yp, unsigned long seed) {
    enum { NX = 47, NY = 31 };
    size_t n = lbm_cells(NX, NY), c, cap;
    static lbm_real X[IP_MD], Y[IP_MD], R[IP_MD], amount[IP_MD], ex[2][IP_MD];
    unsigned char *type = (unsigned char *)malloc(n), *rtype = (unsigned char *)malloc(n);
    lbm_real *frac = (lbm_real *)malloc(n * sizeof(lbm_real)), *rfrac = (lbm_real *)malloc(n * sizeof(lbm_real));
    int *owner = (int *)malloc(n * sizeof(int)), *rowner = (int *)malloc(n * sizeof(int));
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real)), *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *keep = (lbm_real *)malloc(9 * n * sizeof(lbm_real));
    lbm_grid g[2];
    lbm_disks d = lbm_default_disks();
    long *cell, m;
    lbm_real *dm;
    double *w;
    int k, pass, map_same = 1, st = LBM_OK, sample_same, release_same = 1, refused, untouched = 1, q;
    for (c = 0; c < n; ++c) {
        type[c] = c % 13 == 5 ? LBM_SOLID : c % 17 == 3 ? LBM_POROUS : LBM_FLUID;
        rho[c] = (lbm_real)(1 + 0.01 * sin(0.37 * (double)c));
        ux[c] = (lbm_real)(0.01 * cos(0.11 * (double)c));
    }
    for (k = 0; k < 2; ++k) {
        g[k] = lbm_default_grid();
        g[k].work_bytes = lbm_work_bytes(NX, NY);
        g[k].work = malloc(g[k].work_bytes);
        st |= lbm_attach(&g[k], NX, NY, type);
        if (!xp) g[k].left.kind = g[k].right.kind = LBM_EDGE_PRESSURE;
        if (!yp) g[k].bottom.kind = g[k].top.kind = LBM_EDGE_PRESSURE;
    }
    d.n = IP_MD;
    d.x = X;
    d.y = Y;
    d.r = R;
    for (pass = 0; pass < 2; ++pass) {
        ip_disks(NX, NY, seed + (unsigned long)pass, pass, X, Y, R);
        memcpy(rtype, type, n);
        memset(rfrac, 0x5A, n * sizeof(lbm_real));
        memset(rowner, 0x5A, n * sizeof(int));
        memset(frac, 0xA5, n * sizeof(lbm_real));
        memset(owner, 0xA5, n * sizeof(int));
        ref_psm_map(&g[0], &d, rtype, rfrac, rowner);
        for (k = 0; k < 2; ++k) {
            unsigned char *t0 = (unsigned char *)malloc(n);
            memcpy(t0, type, n);
            IP_THREADS(k + 1);
            st |= lbm_psm_map(&g[k], &d, type, frac, owner);
            IP_THREADS(1);
            map_same &= memcmp(type, rtype, n) == 0 && memcmp(frac, rfrac, n * sizeof(lbm_real)) == 0 &&
                        memcmp(owner, rowner, n * sizeof(int)) == 0;
            if (k == 0) memcpy(type, t0, n); /* the second thread count maps from the same start */
            free(t0);
        }
    }
    CHECK(st == LBM_OK && map_same, "maps (x %s, y %s): lbm_psm_map = the whole-box scan, bit for bit",
          xp ? "periodic" : "open", yp ? "periodic" : "open");
    /* both grids: the same types and map (lbm_psm_map set each grid's views), populations */
    for (k = 0; k < 2; ++k) {
        g[k].psm_frac = frac;
        g[k].psm_owner = owner;
        st |= lbm_init_equilibrium(&g[k], rho, ux, NULL);
    }
    cap = lbm_release_capacity(&g[0], &d, (lbm_real)1.5);
    cell = (long *)malloc(cap * sizeof(long));
    dm = (lbm_real *)malloc(cap * sizeof(lbm_real));
    w = (double *)malloc(cap * sizeof(double));
    IP_THREADS(2);
    st |= lbm_sample(&g[0], &d, (lbm_real)1.5, 1, NULL, ex[0]);
    IP_THREADS(1);
    ref_sample(&g[0], &d, (lbm_real)1.5, 1, ex[1], cell, w);
    sample_same = memcmp(ex[0], ex[1], sizeof ex[0]) == 0;
    CHECK(st == LBM_OK && sample_same, "maps (x %s, y %s): lbm_sample = the whole-box scan, bit for bit",
          xp ? "periodic" : "open", yp ? "periodic" : "open");
    /* releasing disks: those with fluid within reach or at their centre (a disk inside
       the large disk 1 with its centre on a solid cell finds none) */
    for (q = 0; q < IP_MD; ++q) {
        int none = ref__neighbourhood(&g[0], (double)X[q], (double)Y[q], (double)R[q] + 1.5, cell, w) == 0 &&
                   ref__centre_cell(&g[0], (double)X[q], (double)Y[q]) < 0;
        amount[q] = (lbm_real)(q % 5 == 2 || none ? 0 : 1e-3 * (1 + q % 7) * (q % 3 == 1 ? -1 : 1));
    }
    m = ref_release_list(&g[1], &d, (lbm_real)1.5, amount, cell, dm, w);
    st |= m > 0 ? lbm_add_mass(&g[1], (int)m, cell, dm) : LBM_ERR_NO_FLUID;
    for (c = 0; c < n; ++c) lbm_populations(&g[0], (long)c, keep + 9 * c);
    refused = lbm_release(&g[0], &d, (lbm_real)1.5, amount, cell, dm, (size_t)(m > 0 ? m - 1 : 0)) == LBM_ERR_CAPACITY;
    for (c = 0; c < n; ++c) {
        lbm_real f[9];
        lbm_populations(&g[0], (long)c, f);
        untouched &= memcmp(f, keep + 9 * c, sizeof f) == 0;
    }
    untouched &= g[0].added == 0;
    st |= lbm_release(&g[0], &d, (lbm_real)1.5, amount, cell, dm, (size_t)m);
    for (c = 0; c < n; ++c) {
        lbm_real f[9], e[9];
        lbm_populations(&g[0], (long)c, f);
        lbm_populations(&g[1], (long)c, e);
        release_same &= memcmp(f, e, sizeof f) == 0;
    }
    release_same &= memcmp(&g[0].added, &g[1].added, sizeof g[0].added) == 0 && g[1].added != 0;
    CHECK(st == LBM_OK && refused && untouched && release_same,
          "maps (x %s, y %s): lbm_release = lbm_add_mass of the whole-box scan's %ld sources, bit for bit "
          "(%ld entries refused: %d)", xp ? "periodic" : "open", yp ? "periodic" : "open", m, m - 1, refused);
    for (k = 0; k < 2; ++k) free(g[k].work);
    free(cell); free(dm); free(w);
    free(type); free(rtype); free(frac); free(rfrac); free(owner); free(rowner); free(rho); free(ux); free(keep);
}
static void ip_maps(void) {
    ip_maps_case(1, 1, 11);
    ip_maps_case(1, 0, 23);
    ip_maps_case(0, 1, 37);
    ip_maps_case(0, 0, 41);
}

static void test_inplace(void) {
    ip_box(LBM_BGK, 0, "periodic box, no cell types, BGK");
    ip_box(LBM_TRT, 2e-5, "periodic box, no cell types, TRT, Guo force");
    ip_channel();
    ip_moving();
    ip_xedges(0);
    ip_xedges(1);
    ip_yedges(0);
    ip_yedges(1);
    ip_porous(0);
    ip_porous(1);
    ip_psm();
    ip_edit();
    ip_narrow(1, 5);
    ip_narrow(2, 6);
    ip_fail();
    ip_maps();
}

#endif
