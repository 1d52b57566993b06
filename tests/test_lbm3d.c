/* test_lbm3d.c - lbm.h's D3Q19 section against analytic and published results.

   duct_poiseuille   force-driven flow in a square duct (walls on the y and z faces, TRT)
                     against the series solution (White, Viscous Fluid Flow, sec. 3-3.3:
                     u = 4 G a^2/(mu pi^3) sum_{n odd} (-1)^((n-1)/2) n^-3 [1 - cosh(n pi
                     z/a)/cosh(n pi/2)] cos(n pi y/a)) and its flow rate (Saadatian and
                     Wong, Appl. Math. E-Notes 20 (2020) 532, eq. 2); L2 error at three
                     sizes and its order; the same duct drawn with solid cells, and run
                     along z, equal to round-off; the profile's symmetries
   couette           a moving face wall: the linear profile, exact
   taylor_green      the 3D Taylor-Green vortex at low Reynolds number: the decay of its
                     mode against exp(-3 nu k^2 t), nu = (tau - 1/2)/3, BGK and TRT, two
                     sizes; the same vortex advected by a uniform velocity (Galilean)
   fast_general      the fast kernel's cells and the general path's, bit for bit
   duct_bits         a duct of wall faces (bounce-back in the fast kernel) and of solid
                     cells (general path), bit for bit
   mass              a closed box with solid cells, walls, a force and sources: mass(0) +
                     added to round-off
   outflow           outflow faces: a uniform flow unchanged, rho u_x per face cell and step
                     counted out and in; an open box's budget mass(0) + added - outflow
   bad_inputs        every refusal with its status, nothing written
   sphere_array      a fixed sphere (partially saturated cells) in a simple cubic periodic
                     array against Zick and Homsy (1982), Table 2, at two resolutions;
                     the volume of the map; the momentum balance; a sphere in gas at rest
                     feels no force
   sphere_spin       a spinning sphere's torque against Stokes' 8 pi mu a^3 w
   duct_light        the float build's duct (N = 16 alone)
   test_inplace3d    the in-place step against the two-set step it replaced, bit for bit,
                     on scenes that use every feature (tests/lbm_inplace3d.h)
   Build: make test (or gcc -std=c99 -O2 -I. tests/test_lbm3d.c -lm). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lbm.h"
#include "check.h"
#include "lbm_inplace3d.h"

/* the round-off checks' scale: 1 in double, 1e7 in float (tests/test_lbm3d_float.c) */
#define T3_EPS (sizeof(lbm_real) == sizeof(float) ? 1e7 : 1.0)

static const double PI = 3.14159265358979323846;

typedef struct {
    lbm_grid3d g;
    unsigned char *type;
    size_t n;
} t3;

static void t3_make(t3 *t, int nx, int ny, int nz) {
    t->g = lbm_default_grid3d();
    t->n = lbm_cells3d(nx, ny, nz);
    t->type = (unsigned char *)calloc(t->n, 1);
    t->g.work_bytes = lbm_work_bytes3d(nx, ny, nz);
    t->g.work = malloc(t->g.work_bytes);
    CHECK(t->type && t->g.work && lbm_attach3d(&t->g, nx, ny, nz, t->type) == LBM_OK, "attach %d %d %d", nx, ny, nz);
}
static void t3_free(t3 *t) {
    free(t->type);
    free(t->g.work);
}
static size_t at(const lbm_grid3d *g, int x, int y, int z) {
    return (size_t)x + (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
}

/* steps until the sum of |u_a| changes by less than rel over `chunk` steps */
static int run_steady(lbm_grid3d *g, int axis, long max_steps, long chunk, double rel, lbm_real *u) {
    double prev = -1;
    long k;
    size_t n = lbm_cells3d(g->nx, g->ny, g->nz), c;
    int st = LBM_OK;
    for (k = 0; k < max_steps && st == LBM_OK; k += chunk) {
        long j;
        double s = 0;
        for (j = 0; j < chunk && st == LBM_OK; ++j) st = lbm_step3d(g);
        lbm_moments3d(g, NULL, axis == 0 ? u : NULL, axis == 1 ? u : NULL, axis == 2 ? u : NULL);
        for (c = 0; c < n; ++c) s += fabs((double)u[c]);
        if (prev > 0 && fabs(s - prev) <= rel * s) break;
        prev = s;
    }
    return st;
}

/* the square duct's series solution at (p, q) in (-a/2, a/2)^2, in units of G a^2 / mu */
static double duct_series(double p, double q) {
    double s = 0;
    int n;
    for (n = 1; n < 200; n += 2) {
        double sg = ((n - 1) / 2) % 2 ? -1 : 1, e = n * PI / 2;
        /* cosh(n pi q)/cosh(n pi/2) without overflow */
        double ch = exp(n * PI * fabs(q) - e) * (1 + exp(-2 * n * PI * fabs(q))) / (1 + exp(-2 * e));
        s += sg / ((double)n * n * n) * (1 - ch) * cos(n * PI * p);
    }
    return 4 / (PI * PI * PI) * s;
}

/* flow rate of the square duct of side a, in units of G a^4 / mu (Saadatian and Wong eq. 2
   with both half-widths a/2: Q = (4/3)(a/2)^4 [1 - (192/pi^5) sum_{n odd} tanh(n pi/2)/n^5]) */
static double duct_flow(void) {
    double s = 0;
    int n;
    for (n = 1; n < 99; n += 2) s += tanh(n * PI / 2) / pow(n, 5);
    return 4.0 / 3.0 / 16.0 * (1 - 192 / pow(PI, 5) * s);
}

/* Duct of N x N cells (walls half a cell beyond them: side a = N) along `axis`, body force
   along it, walls drawn as faces (solid = 0) or as LBM_SOLID cells around the duct
   (solid = 1: N + 2 cells across, every face periodic). Returns the L2 error against the
   series; u gets the profile (N x N, index p + N q over the two transverse axes in order),
   *q the flow rate's relative error. */
static double duct(int N, int axis, int solid, double *u_out, double *qerr) {
    t3 t;
    int M = N + 2 * solid, len = 4, n3[3], a, p, q;
    double tau = 1.5, nu = (tau - 0.5) / 3, G = 0.01 * nu / (0.0737 * N * N), num = 0, den = 0, Q = 0;
    int ax1 = axis == 0 ? 1 : 0, ax2 = axis == 2 ? 1 : 2;
    lbm_real *u;
    for (a = 0; a < 3; ++a) n3[a] = a == axis ? len : M;
    t3_make(&t, n3[0], n3[1], n3[2]);
    u = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.force[axis] = (lbm_real)G;
    if (!solid) {
        t.g.face[2 * ax1].kind = t.g.face[2 * ax1 + 1].kind = LBM_FACE_WALL;
        t.g.face[2 * ax2].kind = t.g.face[2 * ax2 + 1].kind = LBM_FACE_WALL;
    } else {
        size_t c;
        for (c = 0; c < t.n; ++c) {
            int xyz[3];
            xyz[0] = (int)(c % (size_t)n3[0]);
            xyz[1] = (int)(c / (size_t)n3[0] % (size_t)n3[1]);
            xyz[2] = (int)(c / ((size_t)n3[0] * (size_t)n3[1]));
            if (xyz[ax1] == 0 || xyz[ax1] == M - 1 || xyz[ax2] == 0 || xyz[ax2] == M - 1) t.type[c] = LBM_SOLID;
        }
    }
    CHECK(lbm_init_uniform3d(&t.g, 1, 0, 0, 0) == LBM_OK, "init");
    CHECK(lbm_check3d(&t.g, NULL) == LBM_OK, "check");
    CHECK(run_steady(&t.g, axis, 200000, 200, 1e-11 * T3_EPS, u) == LBM_OK, "duct steps");
    for (q = 0; q < N; ++q)
        for (p = 0; p < N; ++p) {
            int xyz[3];
            double ue, um;
            xyz[axis] = 1;
            xyz[ax1] = p + solid;
            xyz[ax2] = q + solid;
            um = (double)u[at(&t.g, xyz[0], xyz[1], xyz[2])] * nu / (G * N * N);
            ue = duct_series((p + 0.5) / N - 0.5, (q + 0.5) / N - 0.5);
            num += (um - ue) * (um - ue);
            den += ue * ue;
            Q += um / ((double)N * N);
            if (u_out) u_out[p + N * q] = um;
        }
    *qerr = Q / duct_flow() - 1;
    free(u);
    t3_free(&t);
    return sqrt(num / den);
}

static void duct_poiseuille(void) {
    int sizes[3] = {8, 16, 32}, i, p, q;
    double e[3], qe[3], *u0 = (double *)malloc(32 * 32 * sizeof(double)), *u1 = (double *)malloc(32 * 32 * sizeof(double));
    double d, sym = 0, qx;
    for (i = 0; i < 3; ++i) {
        e[i] = duct(sizes[i], 0, 0, i == 1 ? u0 : NULL, &qe[i]);
        printf("  square duct N=%d (TRT, Lambda 1/4, tau 1.5): L2 error %.3e, flow rate %+.3e\n", sizes[i], e[i], qe[i]);
    }
    printf("  duct observed order %.2f, %.2f\n", log(e[0] / e[1]) / log(2), log(e[1] / e[2]) / log(2));
    CHECK(e[2] < 3e-3, "duct L2 error at N = 32: %.3g", e[2]);
    CHECK(log(e[0] / e[1]) / log(2) > 1.7 && log(e[1] / e[2]) / log(2) > 1.7, "duct second order: %.3g %.3g %.3g", e[0],
          e[1], e[2]);
    CHECK(fabs(qe[2]) < 3e-3 && fabs(qe[1]) < fabs(qe[0]), "duct flow rate: %.3g %.3g %.3g", qe[0], qe[1], qe[2]);
    /* symmetries of the N = 16 profile: y <-> z, y -> -y */
    for (q = 0; q < 16; ++q)
        for (p = 0; p < 16; ++p) {
            d = fabs(u0[p + 16 * q] - u0[q + 16 * p]) + fabs(u0[p + 16 * q] - u0[15 - p + 16 * q]);
            if (d > sym) sym = d;
        }
    CHECK(sym < 1e-10 * T3_EPS, "duct symmetric: %.3g", sym);
    /* the same duct of solid cells, and along z: the same numbers */
    duct(16, 0, 1, u1, &qx);
    d = 0;
    for (p = 0; p < 256; ++p) d = fmax(d, fabs(u1[p] - u0[p]));
    CHECK(d < 1e-10 * T3_EPS, "faces and solid cells: the same duct (%.3g)", d);
    duct(16, 2, 0, u1, &qx);
    d = 0;
    for (p = 0; p < 256; ++p) d = fmax(d, fabs(u1[p] - u0[p]));
    CHECK(d < 1e-10 * T3_EPS, "duct along z = along x (%.3g)", d);
    duct(16, 1, 1, u1, &qx);
    d = 0;
    for (p = 0; p < 256; ++p) d = fmax(d, fabs(u1[p] - u0[p]));
    CHECK(d < 1e-10 * T3_EPS, "duct along y of solid cells = along x (%.3g)", d);
    free(u0);
    free(u1);
}

/* the duct at N = 16 alone (the float build): its error against the series as in double */
static void duct_light(void) {
    double qe, e = duct(16, 0, 0, NULL, &qe);
    printf("  square duct N=16: L2 error %.3e, flow rate %+.3e\n", e, qe);
    CHECK(e < 2e-3 && fabs(qe) < 7e-3, "duct N = 16: %.3g %.3g", e, qe);
}

/* plane Couette: walls on the y faces, the top one moving at U along x: u = U (y + 1/2)/N */
static void couette(void) {
    t3 t;
    int N = 12, y;
    double U = 0.02, err = 0;
    lbm_real *u;
    t3_make(&t, 4, N, 3);
    u = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.9;
    t.g.face[2].kind = t.g.face[3].kind = LBM_FACE_WALL;
    t.g.face[3].u[0] = (lbm_real)U;
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    CHECK(run_steady(&t.g, 0, 100000, 200, 1e-13 * T3_EPS, u) == LBM_OK, "couette steps");
    for (y = 0; y < N; ++y) err = fmax(err, fabs((double)u[at(&t.g, 2, y, 1)] - U * (y + 0.5) / N));
    CHECK(err < 1e-12 * U * T3_EPS, "Couette exact: %.3g", err);
    /* the shear force on the two walls: rho nu U / N per unit area, opposite */
    CHECK_NEAR(t.g.wall_force[0], 0.0, 1e-12 * T3_EPS, "net wall force of the two walls");
    free(u);
    t3_free(&t);
}

/* The 3D Taylor-Green vortex u = U (sin kx cos ky cos kz, -cos kx sin ky cos kz, 0) on an
   N^3 periodic box, advected by (V, V/2, V/3): its projection on the initial mode decays
   as exp(-3 nu k^2 t) (the nonlinear term feeds other modes; it comes back at O(Re^2)).
   Returns the viscosity measured from the decay over steps, relative to (tau - 1/2)/3. */
static double tg_nu(int N, int collision, double tau, double V) {
    t3 t;
    size_t c;
    double k = 2 * PI / N, U = 0.01, a0 = 0, a1 = 0, nu = (tau - 0.5) / 3, ngot;
    /* half an e-fold of the mode to settle the start, then half an e-fold measured */
    long steps = (long)(0.5 / (3 * nu * k * k)), done = 0;
    lbm_real *rho, *ux, *uy, *uz;
    int x, y, z, s;
    t3_make(&t, N, N, N);
    rho = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    ux = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    uy = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    uz = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    for (z = 0; z < N; ++z)
        for (y = 0; y < N; ++y)
            for (x = 0; x < N; ++x) {
                c = at(&t.g, x, y, z);
                ux[c] = (lbm_real)(V + U * sin(k * x) * cos(k * y) * cos(k * z));
                uy[c] = (lbm_real)(V / 2 - U * cos(k * x) * sin(k * y) * cos(k * z));
                uz[c] = (lbm_real)(V / 3);
                /* the pressure of the vortex, p = rho0 U^2/16 (cos 2kx + cos 2ky)(cos 2kz + 2) */
                rho[c] = (lbm_real)(1 + 3 * U * U / 16 * (cos(2 * k * x) + cos(2 * k * y)) * (cos(2 * k * z) + 2));
            }
    t.g.collision = collision;
    t.g.tau = (lbm_real)tau;
    CHECK(lbm_init_equilibrium3d(&t.g, rho, ux, uy, uz) == LBM_OK, "tg init");
    if (steps < 10) steps = 10;
    for (s = 0; s < 2; ++s) {
        long j;
        double a = 0;
        for (j = 0; j < steps; ++j)
            if (lbm_step3d(&t.g) != LBM_OK) break;
        CHECK(j == steps, "tg steps");
        done += steps;
        lbm_moments3d(&t.g, rho, ux, uy, uz);
        /* the mode in the frame moving with (V, V/2, V/3): x - V t */
        for (z = 0; z < N; ++z)
            for (y = 0; y < N; ++y)
                for (x = 0; x < N; ++x) {
                    double tt = (double)done, X = x - V * tt, Y = y - V / 2 * tt, Z = z - V / 3 * tt;
                    c = at(&t.g, x, y, z);
                    a += ((double)ux[c] - V) * sin(k * X) * cos(k * Y) * cos(k * Z) -
                         ((double)uy[c] - V / 2) * cos(k * X) * sin(k * Y) * cos(k * Z);
                }
        if (s == 0) a0 = a;
        else a1 = a;
    }
    ngot = -log(a1 / a0) / (3 * k * k * (double)steps);
    free(rho);
    free(ux);
    free(uy);
    free(uz);
    t3_free(&t);
    return ngot / nu - 1;
}

static void taylor_green(void) {
    double b16 = tg_nu(16, LBM_BGK, 0.8, 0), b32 = tg_nu(32, LBM_BGK, 0.8, 0), t32 = tg_nu(32, LBM_TRT, 0.8, 0);
    double g32 = tg_nu(32, LBM_TRT, 0.8, 0.05);
    printf("  Taylor-Green 3D: nu / nu(tau) - 1: BGK N=16 %+.2e, N=32 %+.2e; TRT N=32 %+.2e, advected at 0.05 %+.2e\n",
           b16, b32, t32, g32);
    /* the lattice's viscosity error is O(k^2): second order in N */
    CHECK(fabs(b32) < 1e-2 && fabs(t32) < 1e-2, "TG viscosity: %.3g %.3g", b32, t32);
    CHECK(fabs(b16 / b32) > 3 && fabs(b16 / b32) < 5, "TG viscosity error second order in N: %.3g %.3g", b16, b32);
    CHECK(fabs(g32 - t32) < 5e-3, "Galilean: advected TG decays as at rest (%.3g vs %.3g)", g32, t32);
}

/* outflow faces on x: a uniform flow at equilibrium stays as it is, and each step lets
   rho u_x ny nz out through x = nx - 1 (the first moment of f^eq) and as much in at x = 0;
   with a force, walls on y and a solid block, the budget mass0 + added - outflow closes */
static void outflow(void) {
    t3 t;
    lbm_stats s0, s1;
    lbm_real f0[19], f1[19];
    long cell[1];
    lbm_real dm[1] = {(lbm_real)0.02};
    double U = 0.03, d = 0;
    int k, ok = 1, x, y, z, i;
    t3_make(&t, 9, 5, 4);
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.9;
    t.g.face[0].kind = t.g.face[1].kind = LBM_FACE_OUTFLOW;
    lbm_init_uniform3d(&t.g, 1, (lbm_real)U, 0, 0);
    lbm_populations3d(&t.g, 0, f0);
    for (k = 0; k < 20; ++k) ok &= lbm_step3d(&t.g) == LBM_OK;
    CHECK(ok, "steps");
    for (z = 0; z < 4; ++z)
        for (y = 0; y < 5; ++y)
            for (x = 0; x < 9; ++x) {
                lbm_populations3d(&t.g, (long)at(&t.g, x, y, z), f1);
                for (i = 0; i < 19; ++i) d = fmax(d, fabs((double)f1[i] - (double)f0[i]));
            }
    CHECK(d < 1e-14 * T3_EPS, "uniform flow through outflow faces unchanged (%.3g)", d);
    CHECK_REL(t.g.outflow[1], 20 * U * 5 * 4, 1e-12 * T3_EPS, "outflow through x = nx - 1: rho u ny nz per step");
    CHECK_REL(t.g.outflow[0], -20 * U * 5 * 4, 1e-12 * T3_EPS, "inflow through x = 0");
    CHECK(t.g.outflow[2] == 0 && t.g.outflow[5] == 0, "periodic faces count nothing");
    t3_free(&t);

    t3_make(&t, 12, 7, 5);
    for (z = 1; z < 4; ++z)
        for (y = 2; y < 5; ++y) t.type[at(&t.g, 6, y, z)] = LBM_SOLID;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.8;
    t.g.force[0] = (lbm_real)2e-4;
    t.g.face[1].kind = LBM_FACE_OUTFLOW;
    t.g.face[0].kind = LBM_FACE_WALL;
    t.g.face[2].kind = t.g.face[3].kind = LBM_FACE_WALL;
    t.g.face[4].kind = LBM_FACE_OUTFLOW;
    t.g.face[5].kind = LBM_FACE_WALL;
    t.g.face[5].u[0] = (lbm_real)0.02;
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    lbm_get_stats3d(&t.g, &s0);
    cell[0] = (long)at(&t.g, 3, 3, 2);
    for (k = 0; k < 400 && ok; ++k) {
        ok = lbm_step3d(&t.g) == LBM_OK;
        if (k % 40 == 0) ok = ok && lbm_add_mass3d(&t.g, 1, cell, dm) == LBM_OK;
    }
    CHECK(ok, "open box steps");
    lbm_get_stats3d(&t.g, &s1);
    d = 0;
    for (i = 0; i < 6; ++i) d += t.g.outflow[i];
    printf("  open box (outflow faces x+ and z-, walls, force, solid block, sources), 400 steps: outflow %.4g, "
           "mass - (mass0 + added - outflow) = %.2e\n", d, s1.mass - (s0.mass + t.g.added - d));
    CHECK(fabs(d) > 1e-3, "mass left: %.3g", d);
    CHECK(fabs(s1.mass - (s0.mass + t.g.added - d)) < 1e-13 * s1.mass * T3_EPS, "open box budget closes");
    t.g.face[0].kind = LBM_FACE_PERIODIC;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_EDGE, "outflow face opposite a periodic one");
    t3_free(&t);
}

/* one step of a Taylor-Green state with and without a solid cell at (0, 3, 2): the solid
   cell sends its row and the eight rows around it through the general path; every cell of
   those rows that is not next to it is bitwise what the fast kernel gave */
static void fast_general(void) {
    t3 a, b;
    int N = 12, x, y, z, i, ok = 1, cmp = 0;
    size_t c;
    double k = 2 * 3.14159265358979 / N;
    lbm_real *rho, *ux, *uy, fa[19], fb[19];
    t3_make(&a, N, N, N);
    t3_make(&b, N, N, N);
    rho = (lbm_real *)malloc(a.n * sizeof(lbm_real));
    ux = (lbm_real *)malloc(a.n * sizeof(lbm_real));
    uy = (lbm_real *)malloc(a.n * sizeof(lbm_real));
    for (z = 0; z < N; ++z)
        for (y = 0; y < N; ++y)
            for (x = 0; x < N; ++x) {
                c = at(&a.g, x, y, z);
                rho[c] = (lbm_real)(1 + 0.01 * cos(k * (x + 2 * z)));
                ux[c] = (lbm_real)(0.03 * sin(k * x) * cos(k * y) * cos(k * z));
                uy[c] = (lbm_real)(-0.03 * cos(k * x) * sin(k * y) * cos(k * z) + 0.01);
            }
    b.type[at(&b.g, 0, 3, 2)] = LBM_SOLID;
    a.g.collision = b.g.collision = LBM_TRT;
    a.g.tau = b.g.tau = (lbm_real)0.7;
    a.g.force[0] = b.g.force[0] = (lbm_real)1e-5;
    a.g.force[2] = b.g.force[2] = (lbm_real)-2e-5;
    lbm_init_equilibrium3d(&a.g, rho, ux, uy, NULL);
    lbm_init_equilibrium3d(&b.g, rho, ux, uy, NULL);
    CHECK(lbm_step3d(&a.g) == LBM_OK && lbm_step3d(&b.g) == LBM_OK, "steps");
    for (z = 1; z <= 3; ++z)
        for (y = 2; y <= 4; ++y)
            for (x = 0; x < N; ++x) {
                int dx = x == N - 1 ? 1 : x, dy = y - 3, dz = z - 2;
                if (dx * dx + dy * dy + dz * dz <= 2) continue; /* the solid cell's neighbours */
                lbm_populations3d(&a.g, (long)at(&a.g, x, y, z), fa);
                lbm_populations3d(&b.g, (long)at(&b.g, x, y, z), fb);
                for (i = 0; i < 19; ++i) ok &= memcmp(&fa[i], &fb[i], sizeof(lbm_real)) == 0;
                ++cmp;
            }
    CHECK(ok && cmp > 80, "general path = fast kernel, bit for bit, on %d cells", cmp);
    free(rho);
    free(ux);
    free(uy);
    t3_free(&a);
    t3_free(&b);
}

/* two steps of a duct with wall faces at rest (its boundary rows bounce back inside the
   fast kernel) and of the same duct drawn with LBM_SOLID cells (its boundary rows take the
   general path): the same populations bit for bit, the same wall force to round-off */
static void duct_bits(void) {
    t3 a, b;
    int N = 10, L = 5, x, y, z, i, k, ok = 1;
    size_t c;
    lbm_real *rho, *ux, *uy, *uz, fa[19], fb[19];
    t3_make(&a, L, N, N);
    t3_make(&b, L, N + 2, N + 2);
    rho = (lbm_real *)malloc(b.n * sizeof(lbm_real));
    ux = (lbm_real *)malloc(b.n * sizeof(lbm_real));
    uy = (lbm_real *)malloc(b.n * sizeof(lbm_real));
    uz = (lbm_real *)malloc(b.n * sizeof(lbm_real));
    for (k = 0; k < 2; ++k) {
        t3 *t = k ? &b : &a;
        int M = k ? N + 2 : N;
        for (z = 0; z < M; ++z)
            for (y = 0; y < M; ++y)
                for (x = 0; x < L; ++x) {
                    int p = y - k, q = z - k;
                    c = at(&t->g, x, y, z);
                    rho[c] = (lbm_real)(1 + 0.002 * sin(0.7 * p + 0.3 * q + 1.1 * x));
                    ux[c] = (lbm_real)(0.02 * cos(0.5 * p - 0.2 * q + 0.9 * x));
                    uy[c] = (lbm_real)(0.01 * sin(0.4 * p * q + x));
                    uz[c] = (lbm_real)(-0.01 * cos(0.3 * p + 0.8 * q));
                    if (k && (y == 0 || z == 0 || y == M - 1 || z == M - 1)) t->type[c] = LBM_SOLID;
                }
        t->g.collision = LBM_TRT;
        t->g.tau = (lbm_real)0.75;
        t->g.force[0] = (lbm_real)1e-5;
        t->g.force[1] = (lbm_real)3e-6;
        if (!k) t->g.face[2].kind = t->g.face[3].kind = t->g.face[4].kind = t->g.face[5].kind = LBM_FACE_WALL;
        lbm_init_equilibrium3d(&t->g, rho, ux, uy, uz);
        ok &= lbm_step3d(&t->g) == LBM_OK && lbm_step3d(&t->g) == LBM_OK;
    }
    CHECK(ok, "steps");
    for (z = 0; z < N; ++z)
        for (y = 0; y < N; ++y)
            for (x = 0; x < L; ++x) {
                lbm_populations3d(&a.g, (long)at(&a.g, x, y, z), fa);
                lbm_populations3d(&b.g, (long)at(&b.g, x, y + 1, z + 1), fb);
                for (i = 0; i < 19; ++i) ok &= memcmp(&fa[i], &fb[i], sizeof(lbm_real)) == 0;
            }
    CHECK(ok, "wall faces (fast kernel) = solid cells (general path), bit for bit");
    for (i = 0; i < 3; ++i)
        CHECK_NEAR(a.g.wall_force[i], b.g.wall_force[i], 1e-13 * T3_EPS * N * L, "wall force (sums of ~N L rho/3 each)");
    free(rho);
    free(ux);
    free(uy);
    free(uz);
    t3_free(&a);
    t3_free(&b);
}

static void mass(void) {
    t3 t;
    lbm_stats s0, s1;
    long cell[2];
    lbm_real dm[2] = {(lbm_real)0.01, (lbm_real)0.003};
    int x, y, z, k, ok = 1;
    t3_make(&t, 10, 9, 8);
    for (z = 0; z < 8; ++z)
        for (y = 0; y < 9; ++y)
            for (x = 0; x < 10; ++x)
                if ((x - 4.5) * (x - 4.5) + (y - 4) * (y - 4) + (z - 3.5) * (z - 3.5) < 5) t.type[at(&t.g, x, y, z)] = LBM_SOLID;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.7;
    t.g.force[0] = (lbm_real)1e-4;
    t.g.force[1] = (lbm_real)-3e-5;
    t.g.face[4].kind = t.g.face[5].kind = LBM_FACE_WALL;
    t.g.face[5].u[1] = (lbm_real)0.03;
    lbm_init_uniform3d(&t.g, 1, (lbm_real)0.01, 0, 0);
    lbm_get_stats3d(&t.g, &s0);
    cell[0] = (long)at(&t.g, 1, 1, 1);
    cell[1] = (long)at(&t.g, 8, 7, 6);
    for (k = 0; k < 500 && ok; ++k) {
        ok = lbm_step3d(&t.g) == LBM_OK;
        if (k % 50 == 0) ok = ok && lbm_add_mass3d(&t.g, 2, cell, dm) == LBM_OK;
    }
    CHECK(ok, "mass steps");
    lbm_get_stats3d(&t.g, &s1);
    printf("  closed box (solid ball, walls, force, sources), 500 steps: mass - (mass0 + added) = %.2e of %.3g\n",
           s1.mass - (s0.mass + t.g.added), s1.mass);
    CHECK(fabs(s1.mass - (s0.mass + t.g.added)) < 1e-13 * s1.mass * T3_EPS, "mass conserved");
    CHECK_NEAR(t.g.added, 10 * (0.01 + 0.003), 1e-9 * T3_EPS, "added");
    t3_free(&t);
}

/* a 64-bit FNV hash of the work block's state set and the budgets */
static uint64_t state_hash(const lbm_grid3d *g) {
    uint64_t h = 1469598103934665603ull;
    size_t n = lbm_cells3d(g->nx, g->ny, g->nz), c;
    int i;
    lbm_real f[19];
    for (c = 0; c < n; ++c) {
        const unsigned char *b = (const unsigned char *)f;
        size_t j;
        lbm_populations3d(g, (long)c, f);
        for (j = 0; j < sizeof f; ++j) h = (h ^ b[j]) * 1099511628211ull;
    }
    for (i = 0; i < 3; ++i) {
        const unsigned char *b = (const unsigned char *)&g->wall_force[i];
        size_t j;
        for (j = 0; j < sizeof(double); ++j) h = (h ^ b[j]) * 1099511628211ull;
    }
    h ^= (uint64_t)g->steps * 31u + (uint64_t)(g->added * 1e9);
    return h;
}

static void bad_inputs(void) {
    t3 t;
    lbm_grid3d h = lbm_default_grid3d();
    lbm_real f[19], rho[1];
    long where = -2, cell[1];
    uint64_t h0;
    int i;
    /* sizes and work blocks */
    CHECK(lbm_work_bytes3d(0, 4, 4) == 0 && lbm_work_bytes3d(4, -1, 4) == 0 && lbm_cells3d(INT_MAX, INT_MAX, INT_MAX) == 0,
          "invalid sizes");
    CHECK(lbm_attach3d(&h, 4, 4, 4, NULL) == LBM_ERR_WORK_SIZE && h.nx == 0, "no block: nothing set");
    h.work = malloc(lbm_work_bytes3d(4, 4, 4));
    h.work_bytes = lbm_work_bytes3d(4, 4, 4) - 1;
    CHECK(lbm_attach3d(&h, 4, 4, 4, NULL) == LBM_ERR_WORK_SIZE && h.nx == 0, "short block");
    h.work_bytes += 1;
    CHECK(lbm_attach3d(&h, 4, 4, 0, NULL) == LBM_ERR_INVALID_ARGUMENT && h.nx == 0, "bad size");
    h.work = (char *)h.work + 1;
    CHECK(lbm_attach3d(&h, 4, 4, 4, NULL) == LBM_ERR_INVALID_ARGUMENT, "misaligned block");
    h.work = (char *)h.work - 1;
    free(h.work);
    CHECK(lbm_step3d(NULL) == LBM_ERR_INVALID_ARGUMENT, "NULL grid");

    t3_make(&t, 6, 5, 4);
    t.g.force[0] = (lbm_real)1e-5;
    lbm_init_uniform3d(&t.g, 1, (lbm_real)0.02, 0, 0);
    for (i = 0; i < 3; ++i) lbm_step3d(&t.g);
    h0 = state_hash(&t.g);
    t.g.tau = (lbm_real)0.5;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_TAU && lbm_check3d(&t.g, NULL) == LBM_ERR_BAD_TAU, "tau 1/2");
    t.g.tau = 1;
    t.g.collision = LBM_TRT;
    t.g.magic = 0;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_TAU, "magic 0");
    t.g.magic = (lbm_real)0.25;
    t.g.collision = 7;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_INVALID_ARGUMENT, "collision 7");
    t.g.collision = LBM_BGK;
    t.g.force[2] = (lbm_real)NAN;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_NON_FINITE, "NaN force");
    t.g.force[2] = 0;
    t.g.face[0].kind = LBM_FACE_WALL;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_EDGE && lbm_check3d(&t.g, NULL) == LBM_ERR_BAD_EDGE, "one x face periodic");
    t.g.face[1].kind = 5;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_EDGE, "face kind 5");
    t.g.face[1].kind = LBM_FACE_WALL;
    t.g.face[1].u[2] = (lbm_real)INFINITY;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_EDGE, "infinite wall velocity");
    t.g.face[0].kind = t.g.face[1].kind = LBM_FACE_PERIODIC;
    t.g.face[1].u[2] = 0;
    t.type[at(&t.g, 2, 3, 1)] = LBM_POROUS;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_CELL_TYPE, "porous cells are not in 3D");
    CHECK(lbm_check3d(&t.g, &where) == LBM_ERR_BAD_CELL_TYPE && where == (long)at(&t.g, 2, 3, 1), "check: where %ld", where);
    t.type[at(&t.g, 2, 3, 1)] = LBM_PARTIAL;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_BAD_CELL_TYPE, "partial cell without a sphere");
    t.type[at(&t.g, 2, 3, 1)] = LBM_FLUID;
    CHECK(state_hash(&t.g) == h0, "refused steps wrote nothing");
    /* a NaN population, a negative density: refused by the step, nothing written */
    lbm_populations3d(&t.g, (long)at(&t.g, 3, 2, 2), f);
    f[7] = (lbm_real)NAN;
    lbm_set_populations3d(&t.g, (long)at(&t.g, 3, 2, 2), f);
    h0 = state_hash(&t.g);
    CHECK(lbm_check3d(&t.g, &where) == LBM_ERR_NON_FINITE && where == (long)at(&t.g, 3, 2, 2), "check NaN");
    CHECK(lbm_step3d(&t.g) == LBM_ERR_NON_FINITE && state_hash(&t.g) == h0, "NaN population: step refused");
    /* f_1 = -2 streams into (4, 2, 2) (the fast kernel), whose density becomes < 0 */
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    lbm_populations3d(&t.g, (long)at(&t.g, 3, 2, 2), f);
    f[1] = -2;
    lbm_set_populations3d(&t.g, (long)at(&t.g, 3, 2, 2), f);
    h0 = state_hash(&t.g);
    CHECK(lbm_step3d(&t.g) == LBM_ERR_UNSTABLE && state_hash(&t.g) == h0, "negative density: step refused");
    /* the same at the edge of the grid (general path): f_2 of cell 0 goes to x = nx - 1 */
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    lbm_populations3d(&t.g, 0, f);
    f[2] = -2;
    lbm_set_populations3d(&t.g, 0, f);
    h0 = state_hash(&t.g);
    CHECK(lbm_step3d(&t.g) == LBM_ERR_UNSTABLE && state_hash(&t.g) == h0, "negative density at a corner cell");
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    /* init, sources, moments */
    CHECK(lbm_init_uniform3d(&t.g, 0, 0, 0, 0) == LBM_ERR_INVALID_ARGUMENT, "rho 0");
    CHECK(lbm_init_uniform3d(&t.g, 1, (lbm_real)NAN, 0, 0) == LBM_ERR_NON_FINITE, "NaN u");
    rho[0] = 1;
    CHECK(lbm_init_equilibrium3d(&t.g, NULL, NULL, NULL, NULL) == LBM_ERR_INVALID_ARGUMENT, "no rho");
    h0 = state_hash(&t.g);
    cell[0] = (long)t.n;
    CHECK(lbm_add_mass3d(&t.g, 1, cell, rho) == LBM_ERR_INVALID_ARGUMENT, "source out of range");
    cell[0] = 0;
    t.type[0] = LBM_SOLID;
    CHECK(lbm_add_mass3d(&t.g, 1, cell, rho) == LBM_ERR_INVALID_ARGUMENT, "source in a solid cell");
    t.type[0] = LBM_FLUID;
    rho[0] = (lbm_real)INFINITY;
    CHECK(lbm_add_mass3d(&t.g, 1, cell, rho) == LBM_ERR_NON_FINITE, "infinite source");
    CHECK(lbm_populations3d(&t.g, -1, f) == LBM_ERR_INVALID_ARGUMENT && lbm_set_populations3d(&t.g, (long)t.n, f) ==
          LBM_ERR_INVALID_ARGUMENT, "population index");
    CHECK(state_hash(&t.g) == h0 && t.g.added == 0, "refused sources wrote nothing");
    t.g.work_bytes -= 1;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_WORK_SIZE && lbm_moments3d(&t.g, NULL, NULL, NULL, NULL) == LBM_ERR_WORK_SIZE &&
          lbm_check3d(&t.g, NULL) == LBM_ERR_WORK_SIZE, "short block after attach");
    t.g.work_bytes += 1;
    {
        lbm_stats s;
        CHECK(lbm_get_stats3d(&t.g, NULL) == LBM_ERR_INVALID_ARGUMENT, "stats NULL");
        CHECK(lbm_get_stats3d(&t.g, &s) == LBM_OK && fabs(s.mass - (double)t.n) < 1e-12 * T3_EPS * (double)t.n, "stats mass");
    }
    t3_free(&t);
}

/* lattice constants: the 19 velocities distinct, -i their negative, weights' moments */
static void lattice(void) {
    double w = 0, wxx = 0, wxxyy = 0, wxxxx = 0;
    int i, j, ok = 1;
    for (i = 0; i < 19; ++i) {
        int cx = lbm_cx3d(i), cy = lbm_cy3d(i), cz = lbm_cz3d(i), o = lbm_opposite3d(i);
        ok &= lbm_cx3d(o) == -cx && lbm_cy3d(o) == -cy && lbm_cz3d(o) == -cz;
        ok &= cx * cx + cy * cy + cz * cz == (i == 0 ? 0 : i <= 6 ? 1 : 2);
        for (j = 0; j < i; ++j) ok &= !(lbm_cx3d(j) == cx && lbm_cy3d(j) == cy && lbm_cz3d(j) == cz);
        w += (double)lbm_weight3d(i);
        wxx += (double)lbm_weight3d(i) * cx * cx;
        wxxyy += (double)lbm_weight3d(i) * cx * cx * cy * cy;
        wxxxx += (double)lbm_weight3d(i) * cx * cx * cx * cx;
    }
    CHECK(ok, "D3Q19 velocities");
    CHECK_NEAR(w, 1, 1e-6, "sum w");
    CHECK_NEAR(wxx, 1.0 / 3, 1e-6, "sum w cx^2 = c_s^2");
    CHECK_NEAR(wxxyy, 1.0 / 9, 1e-6, "sum w cx^2 cy^2 = c_s^4");
    CHECK_NEAR(wxxxx, 1.0 / 3, 1e-6, "sum w cx^4 = 3 c_s^4");
}

/* A sphere in the simple cubic array of period L at solid fraction phi, driven by a body
   force along x (TRT, tau = 1, B_TAU): K = F / (6 pi mu a U), F = g L^3 (the force per
   sphere of the equivalent pressure gradient), U the superficial velocity; returns
   K / K_ZH - 1. *balance: |sphere force - g sum (1 - B)| relative, *vol: sum of the
   fractions / (4/3 pi a^3) - 1. */
static double sphere_array(int L, double phi, double Kzh, double *balance, double *vol) {
    t3 t;
    double a = L * cbrt(3 * phi / (4 * PI)), tau = 1, nu = (tau - 0.5) / 3, G = 1e-5 * 16.0 / L * 16.0 / L;
    double U = 0, fl = 0, sf = 0, K;
    lbm_real X = (lbm_real)(0.5 * L - 0.3), Y = (lbm_real)(0.5 * L + 0.2), Z = (lbm_real)(0.5 * L + 0.1),
             R = (lbm_real)a;
    lbm_real fx, fy, fz, tx, ty, tz, *frac, *ux;
    int *owner;
    size_t c;
    lbm_spheres3d s = lbm_default_spheres3d();
    t3_make(&t, L, L, L);
    frac = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    ux = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    owner = (int *)malloc(t.n * sizeof(int));
    s.n = 1;
    s.x = &X;
    s.y = &Y;
    s.z = &Z;
    s.r = &R;
    s.fx = &fx;
    s.fy = &fy;
    s.fz = &fz;
    s.tx = &tx;
    s.ty = &ty;
    s.tz = &tz;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.force[0] = (lbm_real)G;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_OK, "psm map");
    CHECK(lbm_init_uniform3d(&t.g, 1, 0, 0, 0) == LBM_OK && lbm_check3d(&t.g, NULL) == LBM_OK, "init, check");
    CHECK(run_steady(&t.g, 0, 40000, 100, 1e-8 * T3_EPS, ux) == LBM_OK, "array steps");
    for (c = 0; c < t.n; ++c) {
        double e = (double)frac[c];
        U += (1 - e) * (double)ux[c];
        fl += 1 - e * (tau - 0.5) / ((1 - e) + (tau - 0.5));
        sf += e;
    }
    U /= (double)t.n;
    K = G * (double)t.n / (6 * PI * nu * a * U);
    *balance = fabs((double)fx - G * fl) / (G * fl) + (fabs((double)fy) + fabs((double)fz)) / (G * fl);
    *vol = sf / (4.0 / 3.0 * PI * a * a * a) - 1;
    free(frac);
    free(ux);
    free(owner);
    t3_free(&t);
    return K / Kzh - 1;
}

static void spheres(void) {
    /* Zick and Homsy (1982), Table 2, simple cubic: phi 0.125, K 4.292 (the value also
       given by Sangani and Acrivos' (1982) series 1/(1 - 1.7601 chi + chi^3 - 1.5593 chi^6
       + 3.9799 chi^8 - 3.0734 chi^10), chi = phi^(1/3), to 0.1 %) */
    double phi = 0.125, Kzh = 4.292, chi = cbrt(phi), Ksa, bal[2], vol[2], e[2], ord, ext;
    int L[2] = {12, 20}, i;
    Ksa = 1 / (1 - 1.7601 * chi + pow(chi, 3) - 1.5593 * pow(chi, 6) + 3.9799 * pow(chi, 8) - 3.0734 * pow(chi, 10));
    CHECK_REL(Ksa, Kzh, 3e-3, "Sangani-Acrivos series = Zick-Homsy at phi 0.125");
    for (i = 0; i < 2; ++i) {
        e[i] = sphere_array(L[i], phi, Kzh, &bal[i], &vol[i]);
        printf("  psm sphere, simple cubic phi=0.125, TRT tau=1, L=%d (a=%.2f): K / Zick-Homsy - 1 = %+.4f, balance %.1e, "
               "volume %+.1e\n",
               L[i], L[i] * cbrt(3 * phi / (4 * PI)), e[i], bal[i], vol[i]);
        CHECK(bal[i] < 1e-4, "momentum balance %.3g", bal[i]);
        CHECK(fabs(vol[i]) < 2e-3, "sphere volume %.3g", vol[i]);
    }
    /* from below, at about second order in the radius (as in 2D); Richardson's
       extrapolation with order 2 from the two radii lands within 4 % */
    ord = log(e[0] / e[1]) / log(cbrt(20.0 / 12.0 * 20.0 / 12.0 * 20.0 / 12.0));
    ext = e[1] + (e[1] - e[0]) / (20.0 * 20.0 / (12.0 * 12.0) - 1);
    printf("  psm sphere: observed order %.2f, extrapolated K / Zick-Homsy - 1 = %+.4f\n", ord, ext);
    CHECK(e[0] < e[1] && e[1] < 0 && e[1] > -0.1, "drag converges to Zick-Homsy from below: %.3g %.3g", e[0], e[1]);
    CHECK(ord > 1.3 && fabs(ext) < 0.04, "order %.3g, extrapolated %.3g", ord, ext);
}

/* a sphere spinning about z in gas at rest (periodic box, solid fraction 0.027): the
   torque against Stokes' -8 pi mu a^3 w (the periodic images change it by O(phi)); by
   symmetry no force and no torque about x or y to the lattice's asymmetry */
static void sphere_spin(void) {
    t3 t;
    int L = 16, k, ok = 1;
    double a = 3, tau = 1, nu = (tau - 0.5) / 3, w = 1e-3, T0, r;
    lbm_real X = (lbm_real)(L / 2.0 + 0.2), Y = (lbm_real)(L / 2.0 - 0.1), Z = (lbm_real)(L / 2.0 + 0.3), R = (lbm_real)a;
    lbm_real wz = (lbm_real)w, fx, fy, fz, tx, ty, tz, *frac;
    int *owner;
    lbm_spheres3d s = lbm_default_spheres3d();
    t3_make(&t, L, L, L);
    frac = (lbm_real *)malloc(t.n * sizeof(lbm_real));
    owner = (int *)malloc(t.n * sizeof(int));
    s.n = 1;
    s.x = &X;
    s.y = &Y;
    s.z = &Z;
    s.r = &R;
    s.wz = &wz;
    s.fx = &fx;
    s.fy = &fy;
    s.fz = &fz;
    s.tx = &tx;
    s.ty = &ty;
    s.tz = &tz;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_OK, "map");
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    for (k = 0; k < 800 && ok; ++k) ok = lbm_step3d(&t.g) == LBM_OK;
    CHECK(ok, "spin steps");
    T0 = -8 * PI * nu * a * a * a * w;
    r = (double)tz / T0;
    printf("  spinning sphere a=3 in a periodic box L=16, TRT tau=1: torque / Stokes = %.4f, |t_xy| / |t_z| = %.1e, "
           "|F| / (|t_z| / a) = %.1e\n", r, (fabs((double)tx) + fabs((double)ty)) / fabs((double)tz),
           (fabs((double)fx) + fabs((double)fy) + fabs((double)fz)) * a / fabs((double)tz));
    CHECK(r > 0.7 && r < 1.0, "spin torque against Stokes: %.4f", r);
    CHECK(fabs((double)tx) + fabs((double)ty) < 3e-3 * fabs((double)tz), "torque about z only");
    CHECK((fabs((double)fx) + fabs((double)fy) + fabs((double)fz)) * a < 3e-3 * fabs((double)tz), "no force");
    free(frac);
    free(owner);
    t3_free(&t);
}

/* a sphere (moving spin 0, velocity 0) in gas at rest: no force, no torque, nothing moves */
static void sphere_at_rest(void) {
    t3 t;
    lbm_real X = (lbm_real)5.3, Y = (lbm_real)4.6, Z = (lbm_real)5.1, R = (lbm_real)2.7;
    lbm_real fx = 1, fy = 1, fz = 1, tx = 1, ty = 1, tz = 1, frac[1000];
    int owner[1000], k, ok = 1;
    lbm_spheres3d s = lbm_default_spheres3d();
    lbm_stats st;
    t3_make(&t, 10, 10, 10);
    s.n = 1;
    s.x = &X;
    s.y = &Y;
    s.z = &Z;
    s.r = &R;
    s.fx = &fx;
    s.fy = &fy;
    s.fz = &fz;
    s.tx = &tx;
    s.ty = &ty;
    s.tz = &tz;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.8;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_OK, "map");
    lbm_init_uniform3d(&t.g, 1, 0, 0, 0);
    for (k = 0; k < 20; ++k) ok &= lbm_step3d(&t.g) == LBM_OK;
    lbm_get_stats3d(&t.g, &st);
    CHECK(ok, "steps");
    CHECK(fabs((double)fx) + fabs((double)fy) + fabs((double)fz) < 1e-13 * T3_EPS && fabs((double)tx) + fabs((double)ty) +
          fabs((double)tz) < 1e-13 * T3_EPS, "sphere at rest: force %.3g %.3g %.3g", (double)fx, (double)fy, (double)fz);
    CHECK(st.u_max < 1e-14 * T3_EPS, "gas stays at rest: %.3g", st.u_max);
    /* a bad sphere is refused with nothing written */
    R = -1;
    frac[0] = 7;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_ERR_INVALID_ARGUMENT && frac[0] == 7, "negative radius");
    R = (lbm_real)2.7;
    X = (lbm_real)NAN;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_ERR_NON_FINITE && frac[0] == 7, "NaN centre");
    X = (lbm_real)5.3;
    CHECK(lbm_step3d(&t.g) == LBM_OK, "step with the map kept");
    /* a sphere moving through gas at rest: force against its motion */
    {
        lbm_real vx = (lbm_real)0.01;
        s.vx = &vx;
        CHECK(lbm_step3d(&t.g) == LBM_OK && lbm_step3d(&t.g) == LBM_OK && fx < 0, "moving sphere: drag %.3g", (double)fx);
    }
    t3_free(&t);
}

/* A sphere whose box is as wide as the period: every cell takes the image nearest the
   centre (the fractions of a row through the centre mirror each other, the sum is the
   sphere's volume); a radius far beyond the grid covers every cell and returns at once;
   a lattice force of 1 is refused. */
static void periodic_images(void) {
    t3 t;
    lbm_real X = (lbm_real)3.5, Y = (lbm_real)3.5, Z = (lbm_real)3.5, R = (lbm_real)3.9;
    lbm_real fx, fy, fz, tx, ty, tz, frac[512];
    int owner[512], i, n_partial = 0;
    double sum = 0, asym = 0, vol = 4.0 / 3.0 * PI * 3.9 * 3.9 * 3.9;
    lbm_spheres3d s = lbm_default_spheres3d();
    t3_make(&t, 8, 8, 8);
    s.n = 1; s.x = &X; s.y = &Y; s.z = &Z; s.r = &R;
    s.fx = &fx; s.fy = &fy; s.fz = &fz; s.tx = &tx; s.ty = &ty; s.tz = &tz;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_OK, "map of a sphere 7.8 wide on a period of 8");
    for (i = 0; i < 512; ++i) sum += t.type[i] == LBM_PARTIAL ? (double)frac[i] : 0;
    for (i = 0; i < 8; ++i) {
        size_t a = at(&t.g, i, 3, 3), b = at(&t.g, 7 - i, 4, 4); /* mirror through (3.5, 3.5, 3.5) */
        asym = fmax(asym, fabs((double)frac[a] - (double)frac[b]));
    }
    CHECK(asym < 1e-6, "fractions mirrored through the centre (%.3g)", asym);
    CHECK(fabs(sum / vol - 1) < 5e-3, "fractions sum to the volume: %.6g of %.6g", sum, vol);
    R = (lbm_real)1.5e9;
    CHECK(lbm_psm_map3d(&t.g, &s, t.type, frac, owner) == LBM_OK, "a radius of 1.5e9 cells");
    for (i = 0; i < 512; ++i) n_partial += t.type[i] == LBM_PARTIAL && frac[i] == 1;
    CHECK(n_partial == 512, "every cell covered: %d", n_partial);
    t.g.spheres = NULL;
    t.g.force[0] = 1;
    CHECK(lbm_step3d(&t.g) == LBM_ERR_INVALID_ARGUMENT, "a lattice force of 1 refused");
    t3_free(&t);
}

int main(void) {
    RUN(lattice);
    RUN(test_inplace3d);
    RUN(bad_inputs);
    RUN(couette);
    RUN(fast_general);
    RUN(duct_bits);
    RUN(mass);
    RUN(outflow);
    RUN(taylor_green);
    RUN(sphere_at_rest);
    RUN(periodic_images);
#ifndef T3_LIGHT
    RUN(duct_poiseuille);
    RUN(spheres);
    RUN(sphere_spin);
    (void)duct_light;
#else
    RUN(duct_light);
    (void)duct_poiseuille;
    (void)spheres;
    (void)sphere_spin;
#endif
    return check_summary();
}
