/* lbm_inplace3d.h - the in-place D3Q19 step (lbm.h) against the two-set step it replaced
   (tests/lbm_ref3d.h), bit for bit, on scenes that use every 3D feature; included by
   test_lbm3d.c (double), test_lbm3d_float.c (float) and test_lbm_omp.c (built with
   -fopenmp: the second copy steps with 2 threads, the first with 1).

   Each scene runs two copies of the grid under test and the reference side by side for
   a dozen or more steps (so after odd and even step counts, the two layouts), the same
   calls between steps applied to all three. After every step the statuses must agree
   and every population of every cell (lbm_populations3d), every budget (added,
   outflow[0..5], wall_force), the step count and each sphere's force and torque must be
   equal to the last bit; at the end lbm_moments3d and lbm_get_stats3d too. Scenes:
   periodic boxes (BGK; TRT with a force) without cell types, a duct between resting wall
   faces with solid cells, moving wall faces, outflow faces (on x, and on all of y with
   walls elsewhere, solid cells beside them), moving partially saturated spheres mapped
   every step (one across the periodic faces, B_TAU and B_EPS) with sources, cell types
   edited by hand between steps and faces switched between periodic and wall, boxes 1
   and 2 cells wide, failing steps (NaN, a negative density, an overflowing population,
   an unknown cell type, a wall moving at 1e200, 1e30 in float) in both layouts, and valid states with a
   negative population (the step then tries every cell first). */
#ifndef LBM_INPLACE3D_H
#define LBM_INPLACE3D_H

#include "lbm_ref3d.h"

#ifdef _OPENMP
#include <omp.h>
#define IP3_THREADS(n) omp_set_num_threads(n)
#else
#define IP3_THREADS(n) ((void)0)
#endif

#define IP3_NS 4

typedef struct ip3_scene {
    const char *name;
    int nx, ny, nz, with_type, spheres, fails, steps;
    lbm_grid3d g[2];
    ref3_grid3d r;
    unsigned char *type[3];
    lbm_real *frac[3];
    int *owner[3];
    lbm_spheres3d s[3];
    lbm_real out[3][6][IP3_NS];
    lbm_real X[IP3_NS], Y[IP3_NS], Z[IP3_NS], R[IP3_NS], V[3][IP3_NS], W[3][IP3_NS];
    void (*between)(struct ip3_scene *sc, int step);
} ip3_scene;

static size_t ip3_n(const ip3_scene *sc) { return lbm_cells3d(sc->nx, sc->ny, sc->nz); }

static void ip3_make(ip3_scene *sc, const char *name, int nx, int ny, int nz, int with_type) {
    size_t n = lbm_cells3d(nx, ny, nz);
    int k;
    memset(sc, 0, sizeof *sc);
    sc->name = name;
    sc->nx = nx;
    sc->ny = ny;
    sc->nz = nz;
    sc->with_type = with_type;
    sc->steps = 13;
    for (k = 0; k < 3; ++k) {
        lbm_spheres3d *s = &sc->s[k];
        sc->type[k] = with_type ? (unsigned char *)calloc(n, 1) : NULL;
        sc->frac[k] = (lbm_real *)calloc(n, sizeof(lbm_real));
        sc->owner[k] = (int *)calloc(n, sizeof(int));
        *s = lbm_default_spheres3d();
        s->x = sc->X;
        s->y = sc->Y;
        s->z = sc->Z;
        s->r = sc->R;
        s->vx = sc->V[0];
        s->vy = sc->V[1];
        s->vz = sc->V[2];
        s->wx = sc->W[0];
        s->wy = sc->W[1];
        s->wz = sc->W[2];
        s->fx = sc->out[k][0];
        s->fy = sc->out[k][1];
        s->fz = sc->out[k][2];
        s->tx = sc->out[k][3];
        s->ty = sc->out[k][4];
        s->tz = sc->out[k][5];
    }
    for (k = 0; k < 2; ++k) {
        lbm_grid3d *g = &sc->g[k];
        *g = lbm_default_grid3d();
        g->work_bytes = lbm_work_bytes3d(nx, ny, nz);
        g->work = malloc(g->work_bytes);
        memset(g->work, 0xA5, g->work_bytes); /* nothing may depend on the block's old bytes */
        lbm_attach3d(g, nx, ny, nz, sc->type[k]);
    }
    sc->r = ref3_default_grid3d();
    sc->r.work_bytes = ref3_work_bytes3d(nx, ny, nz);
    sc->r.work = malloc(sc->r.work_bytes);
    ref3_attach3d(&sc->r, nx, ny, nz, sc->type[2]);
}

static void ip3_free(ip3_scene *sc) {
    int k;
    for (k = 0; k < 3; ++k) {
        free(sc->type[k]);
        free(sc->frac[k]);
        free(sc->owner[k]);
    }
    free(sc->g[0].work);
    free(sc->g[1].work);
    free(sc->r.work);
}

/* the second copy and the reference take the first copy's parameters and cell types */
static void ip3_sync(ip3_scene *sc) {
    lbm_grid3d *a = &sc->g[0], *b = &sc->g[1];
    ref3_grid3d *r = &sc->r;
    int k;
    b->collision = r->collision = a->collision;
    b->tau = r->tau = a->tau;
    b->magic = r->magic = a->magic;
    b->rho_wall = r->rho_wall = a->rho_wall;
    b->psm_weight = r->psm_weight = a->psm_weight;
    for (k = 0; k < 3; ++k) b->force[k] = r->force[k] = a->force[k];
    for (k = 0; k < 6; ++k) b->face[k] = r->face[k] = a->face[k];
    if (sc->with_type) {
        memcpy(sc->type[1], sc->type[0], ip3_n(sc));
        memcpy(sc->type[2], sc->type[0], ip3_n(sc));
    }
}

/* the spheres mapped on each grid (its own type, frac, owner; the second copy with 2
   threads under OpenMP) */
static int ip3_map(ip3_scene *sc) {
    int st0 = lbm_psm_map3d(&sc->g[0], &sc->s[0], sc->type[0], sc->frac[0], sc->owner[0]);
    int st1, st2;
    IP3_THREADS(2);
    st1 = lbm_psm_map3d(&sc->g[1], &sc->s[1], sc->type[1], sc->frac[1], sc->owner[1]);
    IP3_THREADS(1);
    st2 = ref3_psm_map3d(&sc->r, &sc->s[2], sc->type[2], sc->frac[2], sc->owner[2]);
    int ok = CHECK(st0 == st2 && st1 == st2, "%s: psm_map3d statuses %d %d %d", sc->name, st0, st1, st2);
    ok &= CHECK(memcmp(sc->type[0], sc->type[2], ip3_n(sc)) == 0 && memcmp(sc->type[1], sc->type[2], ip3_n(sc)) == 0 &&
                    memcmp(sc->frac[0], sc->frac[2], ip3_n(sc) * sizeof(lbm_real)) == 0 &&
                    memcmp(sc->frac[1], sc->frac[2], ip3_n(sc) * sizeof(lbm_real)) == 0 &&
                    memcmp(sc->owner[0], sc->owner[2], ip3_n(sc) * sizeof(int)) == 0 &&
                    memcmp(sc->owner[1], sc->owner[2], ip3_n(sc) * sizeof(int)) == 0,
                "%s: psm_map3d's types, fractions and owners", sc->name);
    return ok;
}

/* rho and a velocity field with structure on every axis, the same on all three */
static int ip3_init(ip3_scene *sc, double u0) {
    size_t n = ip3_n(sc), c;
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real)), *u[3];
    int k, st[3];
    for (k = 0; k < 3; ++k) u[k] = (lbm_real *)malloc(n * sizeof(lbm_real));
    for (c = 0; c < n; ++c) {
        double x = (double)(c % (size_t)sc->nx), y = (double)(c / (size_t)sc->nx % (size_t)sc->ny),
               z = (double)(c / (size_t)sc->nx / (size_t)sc->ny);
        rho[c] = (lbm_real)(1 + 0.01 * sin(0.7 * x + 1.3 * y - 0.4 * z));
        u[0][c] = (lbm_real)(u0 * sin(0.5 * y + 0.9 * z + 0.2));
        u[1][c] = (lbm_real)(u0 * cos(0.8 * x - 0.3 * z));
        u[2][c] = (lbm_real)(u0 * sin(1.1 * x + 0.6 * y));
    }
    ip3_sync(sc);
    st[0] = lbm_init_equilibrium3d(&sc->g[0], rho, u[0], u[1], u[2]);
    st[1] = lbm_init_equilibrium3d(&sc->g[1], rho, u[0], u[1], u[2]);
    st[2] = ref3_init_equilibrium3d(&sc->r, rho, u[0], u[1], u[2]);
    free(rho);
    for (k = 0; k < 3; ++k) free(u[k]);
    return CHECK(st[0] == LBM_OK && st[1] == LBM_OK && st[2] == LBM_OK, "%s: init", sc->name);
}

/* every population, budget, step count and sphere force of the three equal to the bit */
static int ip3_same(ip3_scene *sc, int step) {
    size_t n = ip3_n(sc), c;
    lbm_real f[3][19];
    int k, bad = 0;
    for (c = 0; c < n && !bad; ++c) {
        int s0 = lbm_populations3d(&sc->g[0], (long)c, f[0]);
        int s1 = lbm_populations3d(&sc->g[1], (long)c, f[1]);
        int s2 = ref3_populations3d(&sc->r, (long)c, f[2]);
        if (s0 || s1 || s2 || memcmp(f[0], f[2], sizeof f[0]) != 0 || memcmp(f[1], f[2], sizeof f[0]) != 0) bad = 1;
    }
    if (!CHECK(!bad, "%s, step %d: cell %ld's populations differ", sc->name, step, (long)c - 1)) return 0;
    for (k = 0; k < 2; ++k) {
        const lbm_grid3d *g = &sc->g[k];
        int i, ok = g->steps == sc->r.steps && memcmp(&g->added, &sc->r.added, sizeof(double)) == 0 &&
                    memcmp(g->outflow, sc->r.outflow, sizeof g->outflow) == 0 &&
                    memcmp(g->wall_force, sc->r.wall_force, sizeof g->wall_force) == 0;
        if (!CHECK(ok, "%s, step %d, copy %d: budgets differ (wall force %.17g vs %.17g)", sc->name, step, k,
                   g->wall_force[0], sc->r.wall_force[0]))
            return 0;
        for (i = 0; sc->spheres && i < 6; ++i)
            if (!CHECK(memcmp(sc->out[k][i], sc->out[2][i], sizeof sc->out[k][i]) == 0,
                       "%s, step %d, copy %d: sphere force / torque %d differs", sc->name, step, k, i))
                return 0;
    }
    return 1;
}

/* one step of all three (the second copy with 2 threads under OpenMP) */
static int ip3_step(ip3_scene *sc, int step) {
    int s0, s1, s2;
    ip3_sync(sc);
    if (sc->spheres && !ip3_map(sc)) return 0;
    IP3_THREADS(1);
    s0 = lbm_step3d(&sc->g[0]);
    IP3_THREADS(2);
    s1 = lbm_step3d(&sc->g[1]);
    IP3_THREADS(1);
    s2 = ref3_step3d(&sc->r);
    if (!CHECK(s0 == s2 && s1 == s2, "%s, step %d: statuses %d %d, reference %d", sc->name, step, s0, s1, s2)) return 0;
    if (s2 != LBM_OK) sc->fails++;
    return ip3_same(sc, step);
}

static void ip3_run(ip3_scene *sc) {
    int t, ok = 1;
    for (t = 0; t < sc->steps && ok; ++t) {
        if (sc->between) sc->between(sc, t);
        ok = ip3_step(sc, t);
    }
    if (ok) {
        size_t n = ip3_n(sc);
        lbm_real *m[3][4];
        lbm_stats st[3];
        int k, i, same = 1;
        for (k = 0; k < 3; ++k)
            for (i = 0; i < 4; ++i) m[k][i] = (lbm_real *)malloc(n * sizeof(lbm_real));
        lbm_moments3d(&sc->g[0], m[0][0], m[0][1], m[0][2], m[0][3]);
        lbm_moments3d(&sc->g[1], m[1][0], m[1][1], m[1][2], m[1][3]);
        ref3_moments3d(&sc->r, m[2][0], m[2][1], m[2][2], m[2][3]);
        lbm_get_stats3d(&sc->g[0], &st[0]);
        lbm_get_stats3d(&sc->g[1], &st[1]);
        ref3_get_stats3d(&sc->r, &st[2]);
        for (k = 0; k < 2; ++k) {
            for (i = 0; i < 4; ++i) same &= memcmp(m[k][i], m[2][i], n * sizeof(lbm_real)) == 0;
            same &= memcmp(&st[k], &st[2], sizeof st[2]) == 0;
        }
        CHECK(same, "%s: moments and stats differ", sc->name);
        for (k = 0; k < 3; ++k)
            for (i = 0; i < 4; ++i) free(m[k][i]);
    }
}

/* the same call on all three, statuses compared */
static void ip3_add_mass(ip3_scene *sc, int n, const long *cell, const lbm_real *dm) {
    int s0 = lbm_add_mass3d(&sc->g[0], n, cell, dm), s1 = lbm_add_mass3d(&sc->g[1], n, cell, dm);
    int s2 = ref3_add_mass3d(&sc->r, n, cell, dm);
    CHECK(s0 == s2 && s1 == s2, "%s: add_mass3d statuses %d %d %d", sc->name, s0, s1, s2);
}
static void ip3_set(ip3_scene *sc, long c, const lbm_real *f) {
    int s0 = lbm_set_populations3d(&sc->g[0], c, f), s1 = lbm_set_populations3d(&sc->g[1], c, f);
    int s2 = ref3_set_populations3d(&sc->r, c, f);
    CHECK(s0 == s2 && s1 == s2, "%s: set_populations3d statuses %d %d %d", sc->name, s0, s1, s2);
}
static long ip3_cell(const ip3_scene *sc, int x, int y, int z) {
    return (long)x + (long)sc->nx * ((long)y + (long)sc->ny * (long)z);
}

/* ---- the scenes' calls between steps ---- */

static void ip3_sources(ip3_scene *sc, int t) {
    long cell[3];
    lbm_real dm[3];
    cell[0] = ip3_cell(sc, 1, 1, 1);
    cell[1] = ip3_cell(sc, sc->nx - 2, sc->ny / 2, sc->nz - 2);
    cell[2] = ip3_cell(sc, sc->nx / 2, 0, sc->nz / 2);
    dm[0] = (lbm_real)(1e-3 * (t + 1));
    dm[1] = (lbm_real)-2e-4;
    dm[2] = (lbm_real)3e-4;
    if (sc->with_type && (sc->type[0][cell[0]] == LBM_SOLID || sc->type[0][cell[1]] == LBM_SOLID ||
                          sc->type[0][cell[2]] == LBM_SOLID))
        return;
    ip3_add_mass(sc, 3, cell, dm);
}

/* spheres moving along a path, spinning, one across the periodic faces */
static void ip3_move(ip3_scene *sc, int t) {
    int q;
    for (q = 0; q < IP3_NS; ++q) {
        sc->X[q] = (lbm_real)(2.5 + 4.1 * q + 0.37 * t);
        sc->Y[q] = (lbm_real)(1.3 + 2.9 * q - 0.21 * t);
        sc->Z[q] = (lbm_real)(-0.4 + 3.3 * q + 0.11 * t);
        sc->R[q] = (lbm_real)(1.2 + 0.5 * q);
        sc->V[0][q] = (lbm_real)(0.01 * (q - 1));
        sc->V[1][q] = (lbm_real)0.004;
        sc->V[2][q] = (lbm_real)(-0.003 * q);
        sc->W[0][q] = (lbm_real)0.002;
        sc->W[1][q] = (lbm_real)(-0.001 * q);
        sc->W[2][q] = (lbm_real)0.003;
    }
    sc->g[0].psm_weight = t % 4 < 2 ? LBM_PSM_B_TAU : LBM_PSM_B_EPS;
    if (t % 3 == 1) ip3_sources(sc, t);
}

/* cell types edited by hand, a face pair switched between periodic and wall */
static void ip3_edit(ip3_scene *sc, int t) {
    long c = ip3_cell(sc, 3 + t % 3, 2, 2 + t % 2);
    sc->type[0][c] = sc->type[0][c] == LBM_SOLID ? LBM_FLUID : LBM_SOLID;
    if (t == 3 || t == 6) sc->type[0][ip3_cell(sc, 0, 1, 1)] = (unsigned char)(t == 3 ? LBM_SOLID : LBM_FLUID);
    if (t == 4 || t == 9) { /* z periodic <-> walls, after an odd and after an even count */
        int k, to = sc->g[0].face[4].kind == LBM_FACE_PERIODIC ? LBM_FACE_WALL : LBM_FACE_PERIODIC;
        for (k = 4; k < 6; ++k) sc->g[0].face[k].kind = to;
    }
    if (t == 7) { /* x periodic -> walls */
        sc->g[0].face[0].kind = sc->g[0].face[1].kind = LBM_FACE_WALL;
    }
    if (t == 11) { /* y walls -> periodic */
        sc->g[0].face[2].kind = sc->g[0].face[3].kind = LBM_FACE_PERIODIC;
    }
    if (t % 4 == 2) ip3_sources(sc, t);
}

/* failing steps in both layouts, each undone (the whole state set back) so that the run
   goes on: a NaN, the 27 cells around one negated (a negative density), two populations
   that stream into one cell near the largest real (an overflowing sum), an unknown type,
   a wall too fast */
static void ip3_faults(ip3_scene *sc, int t) {
    static lbm_real keep[19 * 2000];
    size_t n = ip3_n(sc), c0;
    long c = ip3_cell(sc, 2, 2, 2);
    lbm_real f[19], big = (lbm_real)(sizeof(lbm_real) == sizeof(float) ? 2e38 : 1.7e308);
    int i, dx, dy, dz;
    if (n > 2000) return;
    if (t == 3 || t == 7 || t == 11)
        for (c0 = 0; c0 < n; ++c0) ip3_set(sc, (long)c0, keep + 19 * c0);
    if (t == 2 || t == 6 || t == 10)
        for (c0 = 0; c0 < n; ++c0) lbm_populations3d(&sc->g[0], (long)c0, keep + 19 * c0);
    lbm_populations3d(&sc->g[0], c, f);
    if (t == 2) {
        f[5] = (lbm_real)NAN;
        ip3_set(sc, c, f);
    }
    if (t == 6)
        for (dz = -1; dz <= 1; ++dz)
            for (dy = -1; dy <= 1; ++dy)
                for (dx = -1; dx <= 1; ++dx) {
                    long e = ip3_cell(sc, 2 + dx, 2 + dy, 2 + dz);
                    lbm_populations3d(&sc->g[0], e, f);
                    for (i = 0; i < 19; ++i) f[i] = -f[i];
                    ip3_set(sc, e, f);
                }
    if (t == 10) {
        f[0] = big;
        ip3_set(sc, c, f);
        lbm_populations3d(&sc->g[0], c - 1, f);
        f[1] = big;
        ip3_set(sc, c - 1, f);
    }
    if (t == 4) sc->type[0][ip3_cell(sc, 1, 2, 2)] = 77;
    if (t == 5) sc->type[0][ip3_cell(sc, 1, 2, 2)] = LBM_FLUID;
    if (t == 8) sc->g[0].face[3].u[0] = (lbm_real)(sizeof(lbm_real) == sizeof(float) ? 1e30 : 1e200);
    if (t == 9) sc->g[0].face[3].u[0] = (lbm_real)0.03;
    if (t == 12) { /* a valid state with one negative population: the step tries every cell */
        f[9] = (lbm_real)-1e-3;
        ip3_set(sc, c, f);
    }
}

static void test_inplace3d(void) {
    ip3_scene sc;
    int k;

    ip3_make(&sc, "periodic BGK", 10, 9, 8, 0);
    ip3_init(&sc, 0.05);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "periodic TRT forced", 12, 7, 5, 0);
    sc.g[0].collision = LBM_TRT;
    sc.g[0].tau = (lbm_real)0.71;
    sc.g[0].force[0] = (lbm_real)1e-4;
    sc.g[0].force[1] = (lbm_real)-3e-5;
    sc.g[0].force[2] = (lbm_real)2e-5;
    sc.between = ip3_sources;
    ip3_init(&sc, 0.03);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "duct with solid cells", 11, 8, 9, 1);
    sc.g[0].collision = LBM_TRT;
    sc.g[0].force[0] = (lbm_real)1e-5;
    for (k = 2; k < 6; ++k) sc.g[0].face[k].kind = LBM_FACE_WALL;
    sc.type[0][ip3_cell(&sc, 4, 3, 4)] = sc.type[0][ip3_cell(&sc, 5, 3, 4)] = LBM_SOLID;
    sc.type[0][ip3_cell(&sc, 7, 0, 0)] = LBM_SOLID;
    ip3_init(&sc, 0.02);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "moving wall faces", 9, 8, 7, 1);
    sc.g[0].tau = (lbm_real)0.8;
    for (k = 2; k < 6; ++k) sc.g[0].face[k].kind = LBM_FACE_WALL;
    sc.g[0].face[3].u[0] = (lbm_real)0.05;
    sc.g[0].face[3].u[2] = (lbm_real)0.02;
    sc.g[0].face[4].u[1] = (lbm_real)-0.01;
    sc.type[0][ip3_cell(&sc, 4, 6, 3)] = LBM_SOLID;
    ip3_init(&sc, 0.01);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "outflow on x", 10, 7, 6, 1);
    sc.g[0].collision = LBM_TRT;
    sc.g[0].force[0] = (lbm_real)2e-5;
    sc.g[0].face[0].kind = sc.g[0].face[1].kind = LBM_FACE_OUTFLOW;
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_WALL;
    sc.type[0][ip3_cell(&sc, 1, 3, 2)] = sc.type[0][ip3_cell(&sc, 8, 2, 4)] = LBM_SOLID;
    sc.type[0][ip3_cell(&sc, 0, 5, 5)] = LBM_SOLID;
    sc.between = ip3_sources;
    ip3_init(&sc, 0.02);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "outflow on y, walls on x and z", 8, 9, 7, 1);
    sc.g[0].face[0].kind = sc.g[0].face[1].kind = LBM_FACE_WALL;
    sc.g[0].face[1].u[2] = (lbm_real)0.02;
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_OUTFLOW;
    sc.g[0].face[4].kind = sc.g[0].face[5].kind = LBM_FACE_WALL;
    sc.g[0].force[1] = (lbm_real)1e-5;
    sc.type[0][ip3_cell(&sc, 3, 1, 3)] = sc.type[0][ip3_cell(&sc, 3, 7, 3)] = LBM_SOLID;
    ip3_init(&sc, 0.02);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "moving spheres", 14, 12, 11, 1);
    sc.spheres = 1;
    sc.g[0].collision = LBM_TRT;
    sc.g[0].force[2] = (lbm_real)1e-5;
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_WALL;
    sc.type[0][ip3_cell(&sc, 6, 0, 5)] = LBM_SOLID;
    sc.s[0].n = sc.s[1].n = sc.s[2].n = IP3_NS;
    sc.between = ip3_move;
    ip3_move(&sc, 0);
    ip3_sync(&sc);
    ip3_map(&sc);
    ip3_init(&sc, 0.02);
    sc.steps = 16;
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "types and faces edited", 9, 7, 8, 1);
    sc.g[0].collision = LBM_TRT;
    sc.g[0].force[0] = (lbm_real)1e-5;
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_WALL;
    sc.between = ip3_edit;
    ip3_init(&sc, 0.02);
    sc.steps = 14;
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "one cell wide", 1, 6, 5, 0);
    sc.g[0].force[1] = (lbm_real)1e-5;
    ip3_init(&sc, 0.02);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "two cells wide, walls", 2, 5, 2, 1);
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_WALL;
    sc.g[0].face[3].u[0] = (lbm_real)0.02;
    ip3_init(&sc, 0.02);
    ip3_run(&sc);
    ip3_free(&sc);

    ip3_make(&sc, "failing steps", 8, 6, 6, 1);
    sc.g[0].face[2].kind = sc.g[0].face[3].kind = LBM_FACE_WALL;
    sc.g[0].face[3].u[0] = (lbm_real)0.03;
    sc.between = ip3_faults;
    ip3_init(&sc, 0.02);
    sc.steps = 16;
    ip3_run(&sc);
    CHECK(sc.fails == 5, "failing steps: %d steps failed, expected 5 (NaN, negative density, overflow, type, wall)",
          sc.fails);
    ip3_free(&sc);
}

#endif /* LBM_INPLACE3D_H */
