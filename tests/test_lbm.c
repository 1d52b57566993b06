/* test_lbm.c - lbm.h against analytic solutions of the Navier-Stokes equations.

   Groups (all in lattice units, dx = dt = 1):
     poiseuille      body-force (Guo) channel between bounce-back walls: the L2 error of
                     the steady profile against u(y) = F/(2 rho nu) y'(H - y') (y' from the
                     half-way wall) falls at second order (H = 8, 16, 32, 64) for BGK and
                     TRT (Lambda = 1/4); TRT with Lambda = 3/16 is exact to round-off; the
                     momentum-exchange wall force balances the total body force.
     taylor_green    decay of the kinetic energy E ~ exp(-4 nu k^2 t) on a periodic box:
                     measured nu against (tau - 1/2)/3 within 0.5 %.
     couette         moving top wall: the linear profile, exact to round-off (BGK, TRT).
     pressure        Zou-He density inlet/outlet: Poiseuille profile for the imposed
                     pressure gradient c_s^2 (rho_in - rho_out)/(nx - 1).
     outflow_budget  Zou-He velocity inlet + Zou-He pressure outlet, and a force-driven
                     channel with a velocity inlet + open outflow: mass(t) = mass(0) -
                     outflows to 1e-13, steady in-flux = out-flux.
     sources         closed periodic box with an obstacle and sources: mass conserved to
                     1e-13 relative; invalid sources refused with nothing changed.
     low_viscosity   tau = 1/2 + 1e-6, uniform flow U = 0.2 with a perturbation: BGK's
                     failure is a status with the state left finite; TRT runs the same
                     steps, bounded.
     brinkman        channel filled with a porous medium (Brinkman drag via Guo's force):
                     against the analytic cosh profile, second order at fixed r H.
     psm             Noble-Torczynski partially saturated disks: drag K = g L^2 / (mu U) of
                     a fixed disk in a periodic square array against Sangani and Acrivos
                     (1982) as the resolution grows (second order, from below), momentum
                     balance in steady state, and fluid + disk momentum = m g t for a disk
                     settling under gravity.
     obstacles       labelled walls: Couette between two walls moving at -U and +U (one
                     velocity per label) exact to round-off, the shear force on each wall
                     from lbm_obstacle_forces against rho nu 2U/H; Schaefer-Turek 2D-1
                     (Re = 20) cylinder drag c_D at D = 10 against 5.57953523384 (within
                     5 %); per-obstacle forces add up to the step's wall_force; a
                     bounce-back disk in a periodic square array against Sangani and
                     Acrivos (1982) (K = g L^2 / (mu U)) as the resolution grows, with the
                     force balance.
     obstacle_scan   lbm_obstacle_forces against a scan of every cell written in the test
                     (random resting and moving walls, labels, porous cells, periodic or
                     open edges), force and torque.
     y_edges         Zou-He velocity / pressure and open-outflow edges on y: a channel run
                     along y equals the x channel transposed (to 1e-10 of u_max), mass
                     budget through outflow_y to 1e-13; bad edge combinations refused.
     mass_sum        lbm_get_stats' mass as a compensated sum: 9.4 million
                     populations of fl(0.1) summed exactly, where a plain sum is 1e-10 off.
     checks          tau <= 1/2 refused, lbm_check, statistics (Mach), unit conversion, the
                     work block's size.
     defaults        lbm_default_grid, _edge, _disks clear their structs.
     refusals        issue 10: non-finite disks, overflowing equilibria, unknown cell
                     types, bad partial cells, bad initial values and sources, bad labels,
                     edges, counters and work blocks: each its status, nothing written.
     coupling        lbm_release against an independent count of cells and weights,
                     lbm_sample on a linear density, lbm_cover_cell's mass budget;
                     lbm_sample and lbm_release bit for bit against the neighbourhood
                     walk written out (tests/lbm_walk.h; also in float and with 2
                     threads).
     inplace         the in-place step against the two-grid step it replaced
                     (tests/lbm_ref.h), bit for bit after every step, on scenes that use
                     every feature (tests/lbm_inplace.h; also run in float by
                     test_lbm_float.c and with 1 and 2 threads by test_lbm_omp.c).
     psm_update      lbm_psm_update against lbm_psm_map, bit for bit, over random moves of
                     random subsets of disks (tests/lbm_track.h; also in float and with 2
                     threads). */
#include <float.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "lbm.h"
#include "check.h"
#include "lbm_inplace.h"
#include "lbm_track.h"
#include "lbm_walk.h"

#define PI 3.14159265358979323846

typedef struct tgrid {
    lbm_grid g;
    unsigned char *type;
} tgrid;

static void tg_make(tgrid *t, int nx, int ny, int with_type) {
    size_t n = lbm_cells(nx, ny);
    t->type = with_type ? (unsigned char *)calloc(n, 1) : NULL;
    t->g = lbm_default_grid();
    t->g.work_bytes = lbm_work_bytes(nx, ny);
    t->g.work = calloc(t->g.work_bytes, 1);
    lbm_attach(&t->g, nx, ny, t->type);
}
static void tg_free(tgrid *t) {
    free(t->g.work);
    free(t->type);
}
/* population i of cell c (lbm_populations), and the same set (lbm_set_populations) */
static lbm_real pop(const lbm_grid *g, int i, size_t c) {
    lbm_real f[9];
    lbm_populations(g, (long)c, f);
    return f[i];
}
static void set_pop(lbm_grid *g, int i, size_t c, lbm_real v) {
    lbm_real f[9];
    lbm_populations(g, (long)c, f);
    f[i] = v;
    lbm_set_populations(g, (long)c, f);
}
/* the fluid's mass, as the header reads it back (compensated sum) */
static double grid_mass(const lbm_grid *g) {
    lbm_stats s;
    lbm_get_stats(g, &s);
    return s.mass;
}
/* solid rows at y = 0 and y = ny - 1 (top row of kind top) */
static void tg_walls(tgrid *t, int top) {
    int x, nx = t->g.nx, ny = t->g.ny;
    for (x = 0; x < nx; ++x) {
        t->type[x] = LBM_SOLID;
        t->type[x + (size_t)nx * (ny - 1)] = (unsigned char)top;
    }
}

/* runs until the x velocity of column xc changes by less than tol (absolute) over
   `every` steps; returns the status */
static int run_steady(lbm_grid *g, int xc, double tol, int every, long max_steps, double *prof) {
    int ny = g->ny, y, st = LBM_OK;
    size_t n = lbm_cells(g->nx, g->ny);
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    long s;
    for (y = 0; y < ny; ++y) prof[y] = 0;
    for (s = 0; s < max_steps; s += every) {
        double dmax = 0;
        int k;
        for (k = 0; k < every && st == LBM_OK; ++k) st = lbm_step(g);
        if (st) break;
        lbm_moments(g, NULL, ux, NULL);
        for (y = 0; y < ny; ++y) {
            double u = ux[xc + (size_t)g->nx * y], d = fabs(u - prof[y]);
            if (d > dmax) dmax = d;
            prof[y] = u;
        }
        if (dmax < tol) break;
    }
    free(ux);
    return st;
}

/* Poiseuille between walls, H fluid rows; returns the L2 relative error; *fb the
   relative mismatch of wall force and total body force */
static double poiseuille(int H, int collision, double tau, double magic, double *fb, int *status) {
    tgrid t;
    int nx = 4, ny = H + 2, y;
    double nu = (tau - 0.5) / 3, umax = 0.01, F = 8 * nu * umax / ((double)H * H);
    double *prof = (double *)malloc((size_t)ny * sizeof(double)), e2 = 0, a2 = 0;
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_SOLID);
    t.g.collision = collision;
    t.g.tau = (lbm_real)tau;
    t.g.magic = (lbm_real)magic;
    t.g.force[0] = (lbm_real)F;
    lbm_init_uniform(&t.g, 1, 0, 0);
    *status = run_steady(&t.g, 1, 1e-13 * umax, 500, 4000000, prof);
    for (y = 1; y <= H; ++y) {
        double yy = y - 0.5, ua = F / (2 * nu) * yy * (H - yy);
        e2 += (prof[y] - ua) * (prof[y] - ua);
        a2 += ua * ua;
    }
    *fb = fabs(t.g.wall_force[0] - F * nx * H) / (F * nx * H) + fabs(t.g.wall_force[1]) / (F * nx * H);
    free(prof);
    tg_free(&t);
    return sqrt(e2 / a2);
}

static void test_poiseuille(void) {
    const int Hs[4] = {8, 16, 32, 64};
    const char *name[3] = {"BGK tau=0.8", "TRT L=1/4 tau=0.8", "TRT L=1/4 tau=2"};
    const int coll[3] = {LBM_BGK, LBM_TRT, LBM_TRT};
    const double taus[3] = {0.8, 0.8, 2.0};
    int m, k, st;
    double fb, err;
    for (m = 0; m < 3; ++m) {
        double e[4], order;
        for (k = 0; k < 4; ++k) {
            e[k] = poiseuille(Hs[k], coll[m], taus[m], 0.25, &fb, &st);
            CHECK(st == LBM_OK, "%s H=%d: %s", name[m], Hs[k], lbm_status_message(st));
            CHECK(fb < 1e-9, "%s H=%d: force balance off by %.3g", name[m], Hs[k], fb);
        }
        order = log(e[0] / e[3]) / log(8.0);
        printf("  poiseuille %-18s L2 errors %.3e %.3e %.3e %.3e, order %.3f, force balance %.1e\n",
               name[m], e[0], e[1], e[2], e[3], order, fb);
        CHECK_NEAR(order, 2.0, 0.3, "Poiseuille observed order");
        for (k = 0; k < 3; ++k)
            CHECK_NEAR(log(e[k] / e[k + 1]) / log(2.0), 2.0, 0.3, "Poiseuille order per halving");
    }
    /* TRT with Lambda = 3/16: walls exactly half-way, the parabola exact */
    err = poiseuille(16, LBM_TRT, 1.3, 3.0 / 16.0, &fb, &st);
    printf("  poiseuille TRT L=3/16 tau=1.3 H=16: L2 error %.2e\n", err);
    CHECK(st == LBM_OK && err < 1e-10, "TRT Lambda=3/16 Poiseuille error %.3g", err);
}

static double kinetic_energy(const lbm_grid *g, lbm_real *ux, lbm_real *uy) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    double e = 0;
    lbm_moments(g, NULL, ux, uy);
    for (c = 0; c < n; ++c) e += (double)ux[c] * ux[c] + (double)uy[c] * uy[c];
    return e;
}

static void test_taylor_green(void) {
    const int N = 96;
    const char *name[3] = {"BGK tau=0.8", "TRT tau=0.8", "TRT tau=0.55"};
    const int coll[3] = {LBM_BGK, LBM_TRT, LBM_TRT};
    const double taus[3] = {0.8, 0.8, 0.55};
    size_t n = (size_t)N * N;
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *uy = (lbm_real *)malloc(n * sizeof(lbm_real));
    int m;
    for (m = 0; m < 3; ++m) {
        tgrid t;
        double k = 2 * PI / N, u0 = 0.01, nu = (taus[m] - 0.5) / 3, e1, e2, numeas;
        int x, y, s, st = LBM_OK, t1 = 100, t2;
        t2 = t1 + (int)(0.5 / (4 * nu * k * k)); /* energy falls by e^-0.5 */
        tg_make(&t, N, N, 0);
        t.g.collision = coll[m];
        t.g.tau = (lbm_real)taus[m];
        for (y = 0; y < N; ++y)
            for (x = 0; x < N; ++x) {
                size_t c = (size_t)x + (size_t)N * y;
                ux[c] = (lbm_real)(-u0 * cos(k * x) * sin(k * y));
                uy[c] = (lbm_real)(u0 * sin(k * x) * cos(k * y));
                rho[c] = (lbm_real)(1 - 3 * u0 * u0 / 4 * (cos(2 * k * x) + cos(2 * k * y)));
            }
        lbm_init_equilibrium(&t.g, rho, ux, uy);
        for (s = 0; s < t1 && st == LBM_OK; ++s) st = lbm_step(&t.g);
        e1 = kinetic_energy(&t.g, ux, uy);
        for (; s < t2 && st == LBM_OK; ++s) st = lbm_step(&t.g);
        e2 = kinetic_energy(&t.g, ux, uy);
        CHECK(st == LBM_OK, "%s", lbm_status_message(st));
        numeas = -log(e2 / e1) / (4 * k * k * (t2 - t1));
        printf("  taylor-green %-12s N=%d: nu measured %.6f, (tau-1/2)/3 = %.6f, rel. error %.2e\n",
               name[m], N, numeas, nu, numeas / nu - 1);
        CHECK_REL(numeas, nu, 0.005, "Taylor-Green viscosity");
        tg_free(&t);
    }
    free(rho);
    free(ux);
    free(uy);
}

static void test_couette(void) {
    int m;
    for (m = 0; m < 2; ++m) {
        tgrid t;
        int H = 16, nx = 5, ny = H + 2, y, st;
        double U = 0.05, *prof = (double *)malloc((size_t)ny * sizeof(double)), emax = 0;
        tg_make(&t, nx, ny, 1);
        tg_walls(&t, LBM_MOVING_WALL);
        t.g.collision = m ? LBM_TRT : LBM_BGK;
        t.g.tau = (lbm_real)(m ? 0.6 : 1.7);
        t.g.u_wall[0] = (lbm_real)U;
        lbm_init_uniform(&t.g, 1, 0, 0);
        st = run_steady(&t.g, 2, 1e-15 * U, 2000, 400000, prof);
        CHECK(st == LBM_OK, "%s", lbm_status_message(st));
        for (y = 1; y <= H; ++y) {
            double d = fabs(prof[y] - U * (y - 0.5) / H);
            if (d > emax) emax = d;
        }
        printf("  couette %s tau=%.1f H=%d: max |u - U y/H| / U = %.2e\n", m ? "TRT" : "BGK",
               (double)t.g.tau, H, emax / U);
        CHECK(emax / U < 1e-12, "Couette profile error %.3g", emax / U);
        free(prof);
        tg_free(&t);
    }
}

static void test_pressure(void) {
    tgrid t;
    int H = 16, nx = 81, ny = H + 2, y, st, xc = 40;
    double tau = 0.8, nu = (tau - 0.5) / 3, rin = 1.0005, rout = 0.9995;
    double G = (rin - rout) / 3 / (nx - 1), e2 = 0, a2 = 0, *prof = (double *)malloc((size_t)ny * sizeof(double));
    lbm_real *rho = (lbm_real *)malloc(lbm_cells(nx, ny) * sizeof(lbm_real));
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_SOLID);
    t.g.collision = LBM_TRT;
    t.g.magic = (lbm_real)(3.0 / 16.0);
    t.g.tau = (lbm_real)tau;
    t.g.left.kind = LBM_EDGE_PRESSURE;
    t.g.left.rho = (lbm_real)rin;
    t.g.right.kind = LBM_EDGE_PRESSURE;
    t.g.right.rho = (lbm_real)rout;
    lbm_init_uniform(&t.g, 1, 0, 0);
    st = run_steady(&t.g, xc, 1e-15, 500, 400000, prof);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    lbm_moments(&t.g, rho, NULL, NULL);
    for (y = 1; y <= H; ++y) {
        double yy = y - 0.5, r = rho[xc + (size_t)nx * y], ua = G / (2 * r * nu) * yy * (H - yy);
        e2 += (prof[y] - ua) * (prof[y] - ua);
        a2 += ua * ua;
    }
    {
        double gl = (rho[xc - 1 + (size_t)nx * (H / 2)] - rho[xc + 1 + (size_t)nx * (H / 2)]) / 6;
        printf("  pressure channel rho %.4f -> %.4f, %d x %d, TRT: L2 error vs Poiseuille %.2e (u_max %.3e);"
               " local gradient / imposed %.6f\n", rin, rout, nx, H, sqrt(e2 / a2), prof[H / 2], gl / G);
    }
    CHECK(sqrt(e2 / a2) < 1e-2, "pressure-driven profile L2 error %.3g", sqrt(e2 / a2));
    free(prof);
    free(rho);
    tg_free(&t);
}

/* one channel (with an obstacle) with edges of the given kinds, force-driven when F != 0
   (a velocity inlet + open outflow is left out on purpose: it has no pressure level,
   and the density drifts). Checks the mass budget and steady in-flux = out-flux. */
static void outflow_case(int left_kind, int right_kind, double F, const char *what) {
    tgrid t;
    int H = 12, nx = 40, ny = H + 2, s, st = LBM_OK, y;
    double m0, m1, o0, o1, tau = 0.7, nu = (tau - 0.5) / 3, umax = 0.03;
    lbm_real *uin = (lbm_real *)calloc((size_t)ny, sizeof(lbm_real));
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_SOLID);
    t.type[20 + (size_t)nx * 6] = LBM_SOLID; /* an obstacle */
    for (y = 1; y <= H; ++y) uin[y] = (lbm_real)(umax * 4 * (y - 0.5) * (H - y + 0.5) / (H * H));
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.force[0] = (lbm_real)(F != 0 ? 8 * nu * umax / (H * H) : 0);
    t.g.left.kind = left_kind;
    t.g.left.ux_profile = uin;
    t.g.left.rho = 1;
    t.g.right.kind = right_kind;
    t.g.right.rho = 1;
    lbm_init_uniform(&t.g, 1, 0, 0);
    m0 = grid_mass(&t.g);
    for (s = 0; s < 20000 && st == LBM_OK; ++s) st = lbm_step(&t.g);
    CHECK(st == LBM_OK, "%s: %s", what, lbm_status_message(st));
    m1 = grid_mass(&t.g);
    printf("  %s: mass %.12g -> %.12g, net out left %.6g right %.6g, budget error %.2e\n", what, m0, m1,
           t.g.outflow[0], t.g.outflow[1], (m1 - (m0 - t.g.outflow[0] - t.g.outflow[1])) / m0);
    CHECK_NEAR(m1, m0 - t.g.outflow[0] - t.g.outflow[1], 1e-13 * (m0 + fabs(t.g.outflow[0]) + fabs(t.g.outflow[1])),
               "mass budget through open edges (relative to mass + throughput)");
    CHECK(t.g.outflow[0] < 0 && t.g.outflow[1] > 0, "gas enters left, leaves right");
    o0 = t.g.outflow[0];
    o1 = t.g.outflow[1];
    st = lbm_step(&t.g);
    printf("  %s: steady flux in %.10g out %.10g\n", what, -(t.g.outflow[0] - o0), t.g.outflow[1] - o1);
    CHECK_REL(t.g.outflow[1] - o1, -(t.g.outflow[0] - o0), 1e-6, "steady: out flux = in flux");
    free(uin);
    tg_free(&t);
}

static void test_outflow_budget(void) {
    outflow_case(LBM_EDGE_VELOCITY, LBM_EDGE_PRESSURE, 0, "velocity inlet -> pressure outlet");
    outflow_case(LBM_EDGE_PRESSURE, LBM_EDGE_OUTFLOW, 1, "forced, pressure inlet -> open outflow");
}

static void test_sources(void) {
    tgrid t;
    int N = 32, s, st = LBM_OK, x, y, i;
    long cells[4];
    lbm_real dm[4];
    double m0, m1, added = 0;
    tg_make(&t, N, N, 1);
    for (y = 12; y < 18; ++y)
        for (x = 10; x < 14; ++x) t.type[x + N * y] = LBM_SOLID;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.9;
    t.g.force[0] = (lbm_real)2e-5;
    t.g.force[1] = (lbm_real)-1e-5;
    lbm_init_uniform(&t.g, 1, 0, 0);
    m0 = grid_mass(&t.g);
    cells[0] = 9 + N * 12;
    cells[1] = 0;
    cells[2] = N * N - 1;
    cells[3] = 20 + N * 16;
    for (s = 0; s < 2000 && st == LBM_OK; ++s) {
        for (i = 0; i < 4; ++i) {
            dm[i] = (lbm_real)(1e-4 * (1 + 0.37 * i) * (1 + sin(0.01 * s)));
            added += dm[i];
        }
        st = lbm_add_mass(&t.g, 4, cells, dm);
        if (st == LBM_OK) st = lbm_step(&t.g);
    }
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    m1 = grid_mass(&t.g);
    printf("  sources: mass %.15g + added %.6g -> %.15g, relative error %.2e\n", m0, added, m1,
           (m1 - (m0 + added)) / m1);
    CHECK_REL(m1, m0 + added, 1e-13, "closed box mass with sources");
    CHECK_REL(t.g.added, added, 1e-13, "g.added counts the sources");
    /* refused sources change nothing */
    cells[1] = 11 + N * 13; /* solid */
    st = lbm_add_mass(&t.g, 4, cells, dm);
    CHECK(st == LBM_ERR_INVALID_ARGUMENT, "source on a solid cell refused: %d", st);
    cells[1] = -3;
    CHECK(lbm_add_mass(&t.g, 4, cells, dm) == LBM_ERR_INVALID_ARGUMENT, "negative cell refused");
    CHECK_REL(grid_mass(&t.g), m1, 1e-15, "refused sources left the state alone");
    tg_free(&t);
}

/* Channel filled with a porous medium (Brinkman): nu u'' - sigma u + F = 0 between
   no-slip walls at y' = 0, H: u = (F/sigma) [1 - cosh(r (y' - H/2)) / cosh(r H/2)],
   r = sqrt(sigma/nu); and a half-porous channel's Darcy velocity F/sigma deep inside. */
static double brinkman(int H, double sigma, int collision, double magic) {
    tgrid t;
    int nx = 4, ny = H + 2, y, x, st;
    double tau = 0.8, nu = (tau - 0.5) / 3, F = 1e-5, r = sqrt(sigma / nu), e2 = 0, a2 = 0;
    double *prof = (double *)malloc((size_t)ny * sizeof(double));
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_SOLID);
    for (y = 1; y <= H; ++y)
        for (x = 0; x < nx; ++x) t.type[x + (size_t)nx * y] = LBM_POROUS;
    t.g.sigma_all = (lbm_real)sigma;
    t.g.collision = collision;
    t.g.magic = (lbm_real)magic;
    t.g.tau = (lbm_real)tau;
    t.g.force[0] = (lbm_real)F;
    lbm_init_uniform(&t.g, 1, 0, 0);
    st = run_steady(&t.g, 1, 1e-13 * F / sigma, 500, 400000, prof);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    for (y = 1; y <= H; ++y) {
        double yy = y - 0.5, ua = F / sigma * (1 - cosh(r * (yy - 0.5 * H)) / cosh(0.5 * r * H));
        e2 += (prof[y] - ua) * (prof[y] - ua);
        a2 += ua * ua;
    }
    free(prof);
    tg_free(&t);
    return sqrt(e2 / a2);
}

static void test_brinkman(void) {
    long where;
    double e16 = brinkman(16, 0.004, LBM_TRT, 0.25), e32 = brinkman(32, 0.001, LBM_TRT, 0.25);
    double e3 = brinkman(32, 0.001, LBM_TRT, 3.0 / 16.0);
    /* r H = 4.9 in both (sigma scaled with 1/H^2): the same flow at two resolutions */
    printf("  brinkman TRT L=1/4: L2 error %.3e (H=16), %.3e (H=32), order %.2f; L=3/16 H=32: %.3e\n", e16, e32,
           log(e16 / e32) / log(2.0), e3);
    CHECK(e32 < 2e-3, "Brinkman profile L2 error %.3g", e32);
    CHECK_NEAR(log(e16 / e32) / log(2.0), 2.0, 0.3, "Brinkman observed order");
    {
        tgrid t;
        tg_make(&t, 4, 4, 1);
        t.type[5] = LBM_POROUS;
        t.g.sigma_all = (lbm_real)2.5;
        lbm_init_uniform(&t.g, 1, 0, 0);
        CHECK(lbm_check(&t.g, &where) == LBM_ERR_BAD_CELL_TYPE && where == 5, "sigma >= 2 refused by lbm_check");
        tg_free(&t);
    }
}

/* Fixed disk at the centre of a periodic L x L box (a square array of cylinders, solid
   fraction phi = pi R^2 / L^2 = 0.05), driven by a body force. Reference: Sangani and
   Acrivos (1982), square array, F / (mu U) = 4 pi / (-ln(phi)/2 - 0.738 + phi - 0.887 phi^2
   + 2.039 phi^3), U the mean (superficial) velocity. Also the momentum balance:
   steady disk force = body force on the fluid part, sum_c (1 - B_c) F_b. */
static double psm_array_opt(int L, int collision, double tau, int area, int weight, double *balance) {
    tgrid t;
    size_t n = (size_t)L * L, c;
    double phi = 0.05, nu = (tau - 0.5) / 3;
    lbm_real R = (lbm_real)(L * sqrt(phi / PI)), X = (lbm_real)(0.5 * L - 0.3), Y = (lbm_real)(0.5 * L + 0.2);
    lbm_real fx = 0, fy = 0, tq = 0;
    double Fb = 1e-6 * 32.0 / L * 32.0 / L, U = 0, fluid = 0, K, Ksa;
    /* the slowest mode, the mean flow, relaxes at ~ 12 nu / L^2 (drag coefficient F/(mu U)
       ~ 12 at phi = 0.05): 3 L^2 / nu steps are ~ 36 e-folds */
    long steps = (long)(3.0 * L * L / nu), k;
    lbm_real *frac = (lbm_real *)malloc(n * sizeof(lbm_real)), *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    int *owner = (int *)malloc(n * sizeof(int)), st;
    lbm_disks d = lbm_default_disks();
    d.n = 1;
    d.x = &X;
    d.y = &Y;
    d.r = &R;
    d.fx = &fx;
    d.fy = &fy;
    d.torque = &tq;
    tg_make(&t, L, L, 1);
    t.g.collision = collision;
    t.g.tau = (lbm_real)tau;
    t.g.force[0] = (lbm_real)Fb;
    t.g.psm_area = area;
    t.g.psm_weight = weight;
    CHECK(lbm_psm_map(&t.g, &d, t.type, frac, owner) == LBM_OK, "psm map");
    lbm_init_uniform(&t.g, 1, 0, 0);
    for (k = 0, st = LBM_OK; k < steps && st == LBM_OK; ++k) st = lbm_step(&t.g);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    lbm_moments(&t.g, NULL, ux, NULL);
    for (c = 0; c < n; ++c) {
        double e = (double)frac[c], B = weight == LBM_PSM_B_EPS ? e : e * (tau - 0.5) / ((1 - e) + (tau - 0.5));
        U += (1 - e) * ux[c];
        fluid += 1 - B;
    }
    U /= (double)n;
    *balance = fabs(fx - Fb * fluid) / (Fb * fluid) + fabs(fy) / (Fb * fluid);
    /* Sangani and Acrivos' F is the force per cylinder of the pressure-driven array, the
       mean gradient times the whole cell, G L^2: with the body force g on the fluid in
       place of G, F = g L^2 (the disk itself takes g times the fluid area; the rest is
       what the mean gradient would push on the disk's own area) */
    K = Fb * (double)n / (nu * U);
    Ksa = 4 * PI / (-0.5 * log(phi) - 0.738 + phi - 0.887 * phi * phi + 2.039 * phi * phi * phi);
    free(frac);
    free(ux);
    free(owner);
    tg_free(&t);
    return K / Ksa - 1;
}

static double psm_array(int L, int collision, double tau, double *balance) {
    return psm_array_opt(L, collision, tau, LBM_PSM_AREA_SAMPLED, LBM_PSM_B_TAU, balance);
}

/* LBM_PSM_AREA_EXACT: each cut cell's fraction against the area of the disk inside it
   integrated here (the vertical chord clipped to the cell, midpoint rule on 200,000
   columns), and the fractions of a disk summing to pi R^2; the sampled fractions within
   1/16 of the same areas (4/64 of 8 x 8 sub-centres can be on the wrong side). */
static void psm_exact_area(void) {
    tgrid t[2];
    const int L = 24;
    size_t n = (size_t)L * L, c;
    lbm_real X = (lbm_real)11.37, Y = (lbm_real)12.81, R = (lbm_real)4.3;
    lbm_real *frac[2];
    int *owner = (int *)malloc(n * sizeof(int)), k, ncut = 0;
    double worst = 0, worst_s = 0, sum = 0;
    lbm_disks d = lbm_default_disks();
    d.n = 1;
    d.x = &X;
    d.y = &Y;
    d.r = &R;
    for (k = 0; k < 2; ++k) {
        frac[k] = (lbm_real *)malloc(n * sizeof(lbm_real));
        tg_make(&t[k], L, L, 1);
        t[k].g.psm_area = k ? LBM_PSM_AREA_EXACT : LBM_PSM_AREA_SAMPLED;
        CHECK(lbm_psm_map(&t[k].g, &d, t[k].type, frac[k], owner) == LBM_OK, "psm map (area %d)", k);
    }
    for (c = 0; c < n; ++c) {
        double cx = (double)(c % (size_t)L), cy = (double)(c / (size_t)L), a = 0;
        int m, M = 200000;
        sum += (double)frac[1][c];
        if ((double)frac[1][c] <= 0 || (double)frac[1][c] >= 1) continue;
        for (m = 0; m < M; ++m) {
            double u = cx - 0.5 + (m + 0.5) / M - (double)X, h2 = (double)R * (double)R - u * u, h, lo, hi;
            if (h2 <= 0) continue;
            h = sqrt(h2);
            lo = (double)Y - h > cy - 0.5 ? (double)Y - h : cy - 0.5;
            hi = (double)Y + h < cy + 0.5 ? (double)Y + h : cy + 0.5;
            if (hi > lo) a += (hi - lo) / M;
        }
        if (fabs((double)frac[1][c] - a) > worst) worst = fabs((double)frac[1][c] - a);
        if (fabs((double)frac[0][c] - a) > worst_s) worst_s = fabs((double)frac[0][c] - a);
        ++ncut;
    }
    printf("  psm exact area: %d cut cells, worst |fraction - integrated area| %.1e (sampled: %.1e); sum / (pi R^2) - 1 = %.1e\n",
           ncut, worst, worst_s, sum / (PI * (double)R * (double)R) - 1);
    CHECK(ncut > 20 && worst < 1e-6, "exact fractions = the integrated areas: %.3g", worst);
    CHECK(worst_s < 1.0 / 16 && worst_s > worst, "sampled fractions within 1/16 of the areas: %.3g", worst_s);
    CHECK_NEAR(sum, PI * (double)R * (double)R, 1e-12 * PI * (double)R * (double)R, "exact fractions sum to pi R^2");
    t[1].g.psm_area = 2;
    CHECK(lbm_psm_map(&t[1].g, &d, t[1].type, frac[1], owner) == LBM_ERR_INVALID_ARGUMENT, "unknown psm_area refused");
    for (k = 0; k < 2; ++k) {
        free(frac[k]);
        tg_free(&t[k]);
    }
    free(owner);
}

/* A disk released in a periodic box at rest, pulled by gravity g (host integration,
   v += (F_hydro + m g) dt / m, x += v dt, re-mapped every step): the momentum of fluid
   + disk grows as m g t exactly (to round-off); and it approaches a terminal speed. */
static void psm_settling(void) {
    tgrid t;
    int L = 48, s, st = LBM_OK, i;
    size_t n = (size_t)L * L, c;
    lbm_real X = 24, Y = 30, R = 5, vx = 0, vy = 0, om = 0, fx, fy, tq;
    double m = 2.0 * PI * R * R, grav = -2e-6;
    double p0, p1, pd = 0;
    lbm_real *frac = (lbm_real *)malloc(n * sizeof(lbm_real));
    int *owner = (int *)malloc(n * sizeof(int));
    lbm_disks d = lbm_default_disks();
    d.n = 1;
    d.x = &X;
    d.y = &Y;
    d.r = &R;
    d.vx = &vx;
    d.vy = &vy;
    d.omega = &om;
    d.fx = &fx;
    d.fy = &fy;
    d.torque = &tq;
    tg_make(&t, L, L, 1);
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)0.8;
    lbm_init_uniform(&t.g, 1, 0, 0);
    for (s = 0; s < 3000 && st == LBM_OK; ++s) {
        lbm_psm_map(&t.g, &d, t.type, frac, owner);
        st = lbm_step(&t.g);
        vx += fx / m;
        vy += fy / m + grav;
        om += tq / (0.5 * m * R * R);
        X += vx;
        Y += vy;
        if (Y < 0) Y += L;
    }
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    p0 = 0;
    p1 = m * vy;
    for (c = 0; c < n; ++c)
        for (i = 0; i < 9; ++i) p1 += lbm_cy(i) * (double)pop(&t.g, i, c);
    pd = m * grav * s;
    printf("  psm settling disk R=%g in %dx%d: v = (%.3e, %.3e) after %d steps; momentum fluid + disk %.12e,"
           " m g t = %.12e\n", R, L, L, vx, vy, s, p1, pd);
    CHECK_NEAR(p1 - p0, pd, 1e-10 * fabs(pd), "fluid + disk momentum = m g t");
    CHECK(vy < 0 && fabs(vx) < 1e-3 * fabs(vy), "settles straight down");
    free(frac);
    free(owner);
    tg_free(&t);
}

static void test_psm(void) {
    const int Ls[3] = {16, 32, 48};
    double e[3], bal;
    int k;
    for (k = 0; k < 3; ++k) {
        e[k] = psm_array(Ls[k], LBM_TRT, 1.0, &bal);
        printf("  psm periodic array phi=0.05, tau=1, L=%d (R=%.2f): drag / Sangani-Acrivos - 1 = %+.4f, momentum balance %.1e\n",
               Ls[k], Ls[k] * sqrt(0.05 / PI), e[k], bal);
        CHECK(bal < 1e-10, "disk force balances the body force: %.3g", bal);
    }
    /* K = g L^2 / (mu U): the drag approaches Sangani-Acrivos from below at second order
       (each step of resolution cuts the error by more than (R_1/R_2)^1.5) */
    printf("  psm array: observed order %.2f (R 2 -> 4), %.2f (R 4 -> 6)\n", log(e[0] / e[1]) / log(2.0),
           log(e[1] / e[2]) / log(1.5));
    CHECK(e[0] < e[1] && e[1] < e[2] && e[2] < 0 && e[2] > -0.03, "drag converges to Sangani-Acrivos from below: %.3g %.3g %.3g",
          e[0], e[1], e[2]);
    CHECK(log(e[0] / e[1]) / log(2.0) > 1.5 && log(e[1] / e[2]) / log(1.5) > 1.5, "second order: %.3g %.3g %.3g", e[0],
          e[1], e[2]);
    psm_settling();
    psm_exact_area();
    {   /* the other combinations of area and weighting: the disk force balances the body
           force on the fluid part, sum_c (1 - B_c) g, with B_c from each form */
        int area, weight;
        for (area = 0; area < 2; ++area)
            for (weight = 0; weight < 2; ++weight) {
                double ek;
                if (!area && !weight) continue;
                ek = psm_array_opt(16, LBM_TRT, 0.8, area, weight, &bal);
                printf("  psm array phi=0.05, tau=0.8, L=16, area %s, B %s: drag / Sangani-Acrivos - 1 = %+.4f, balance %.1e\n",
                       area ? "exact" : "sampled", weight ? "eps" : "tau form", ek, bal);
                CHECK(bal < 1e-10 && ek < 0 && ek > -0.3, "area %d, weight %d: force balance %.3g, drag %.3g", area, weight,
                      bal, ek);
            }
    }
    {   /* a disk spinning in fluid at rest feels a torque against its rotation, no net force */
        tgrid t;
        lbm_real X = 20, Y = 20, R = 6, om = (lbm_real)1e-3, fx, fy, tq;
        lbm_real frac[40 * 40];
        int owner[40 * 40], s, st = LBM_OK;
        lbm_disks d = lbm_default_disks();
        d.n = 1;
        d.x = &X;
        d.y = &Y;
        d.r = &R;
        d.omega = &om;
        d.fx = &fx;
        d.fy = &fy;
        d.torque = &tq;
        tg_make(&t, 40, 40, 1);
        t.g.collision = LBM_TRT;
        lbm_psm_map(&t.g, &d, t.type, frac, owner);
        lbm_init_uniform(&t.g, 1, 0, 0);
        for (s = 0; s < 300 && st == LBM_OK; ++s) st = lbm_step(&t.g);
        printf("  psm spinning disk R=6, omega=1e-3: torque %.4e, force (%.1e, %.1e)\n", tq, fx, fy);
        CHECK(st == LBM_OK && tq < 0, "torque opposes the spin: %g", tq);
        CHECK(fabs(fx) + fabs(fy) < 1e-6 * fabs(tq) / R, "no net force on a centred spinning disk");
        tg_free(&t);
    }
    {   /* the solid fractions add up to the disk's area */
        tgrid t;
        lbm_real X = (lbm_real)10.3, Y = (lbm_real)0.7, R = (lbm_real)6.4, fx, fy, tq;
        double sum = 0;
        lbm_real frac[32 * 24];
        int owner[32 * 24], c, bad = 0;
        lbm_disks d = lbm_default_disks();
        d.n = 1;
        d.x = &X;
        d.y = &Y;
        d.r = &R;
        d.fx = &fx;
        d.fy = &fy;
        d.torque = &tq;
        tg_make(&t, 32, 24, 1);
        CHECK(lbm_psm_map(&t.g, &d, t.type, frac, owner) == LBM_OK, "psm map across the periodic y edge");
        for (c = 0; c < 32 * 24; ++c) {
            sum += frac[c];
            bad += (frac[c] > 0) != (t.type[c] == LBM_PARTIAL && owner[c] == 0);
        }
        CHECK(bad == 0, "%d cells marked wrongly", bad);
        CHECK_REL(sum, PI * R * R, 2e-3, "sum of solid fractions = disk area");
        tg_free(&t);
    }
}

/* ---- labelled obstacles: per-obstacle momentum exchange, one velocity per moving wall ---- */

/* Schaefer-Turek 2D-1 (Schaefer and Turek 1996, reference values of John and Matthies
   2001): channel 2.2 x 0.41, cylinder D = 0.1 centred at (0.2, 0.2), parabolic inlet
   U_max = 0.3 (U_mean = 0.2), nu = 1e-3, Re = U_mean D / nu = 20, rho = 1;
   c_D = 2 F_x / (rho U_mean^2 D) = 5.57953523384, c_L = 0.010618948146. Here D cells
   across, a staircase bounce-back disk (cells whose centre lies inside the circle; the
   centre put half a cell downstream, at x = 2D + 1/2, so that the staircase is
   symmetric, 10 x 10 cells for D = 10), Zou-He velocity inlet, Zou-He pressure outlet,
   half-way bounce-back walls, TRT (Lambda = 3/16), U_mean = 0.05 in lattice units
   (Ma = 0.13 at U_max), started from the undisturbed Poiseuille flow and run until c_D
   changes by < 1e-4 relative over 1000 steps. The drag comes from lbm_obstacle_forces
   (label 0 on the cylinder, the walls labelled 1, 2). */
static double schaefer_turek(int D, double *cl, double *ratio_walls, long *steps_run, int *status) {
    tgrid t;
    int H = (int)(4.1 * D + 0.5), nx = 22 * D + 1, ny = H + 2, x, y, st = LBM_OK, k;
    double um = 0.05, nu = um * D / 20.0, tau = 0.5 + 3 * nu, xc = 2.0 * D + 0.5, yc = 2.0 * D + 0.5, r = 0.5 * D;
    lbm_real fx[3], fy[3];
    double last = 0, cd = 0;
    size_t n = lbm_cells(nx, ny), c;
    lbm_real *uin = (lbm_real *)calloc((size_t)ny, sizeof(lbm_real));
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real)), *ux = (lbm_real *)calloc(n, sizeof(lbm_real));
    int *lab = (int *)malloc(n * sizeof(int));
    long s;
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_SOLID);
    for (y = 1; y <= H; ++y) uin[y] = (lbm_real)(1.5 * um * 4 * (y - 0.5) * (H - y + 0.5) / ((double)H * H));
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) {
            c = (size_t)x + (size_t)nx * y;
            lab[c] = y == 0 ? 1 : y == ny - 1 ? 2 : -1;
            rho[c] = 1;
            ux[c] = uin[y];
            if ((x - xc) * (x - xc) + (y - yc) * (y - yc) <= r * r) {
                t.type[c] = LBM_SOLID;
                lab[c] = 0;
            }
        }
    t.g.collision = LBM_TRT;
    t.g.magic = (lbm_real)(3.0 / 16.0);
    t.g.tau = (lbm_real)tau;
    t.g.left.kind = LBM_EDGE_VELOCITY;
    t.g.left.ux_profile = uin;
    t.g.right.kind = LBM_EDGE_PRESSURE;
    t.g.right.rho = 1;
    t.g.obstacle = lab;
    t.g.n_obstacles = 3;
    lbm_init_equilibrium(&t.g, rho, ux, NULL); /* start from the undisturbed Poiseuille flow */
    for (s = 0; s < 100000; s += 1000) {
        for (k = 0; k < 1000 && st == LBM_OK; ++k) st = lbm_step(&t.g);
        if (st) break;
        lbm_obstacle_forces(&t.g, fx, fy, NULL, NULL, NULL);
        cd = 2 * fx[0] / (um * um * D);
        if (fabs(cd - last) < 1e-4 * fabs(cd)) break;
        last = cd;
    }
    s += 1000;
    *cl = 2 * fy[0] / (um * um * D);
    *steps_run = s;
    *status = st;
    /* the next step's total wall force is the sum over the labels */
    lbm_obstacle_forces(&t.g, fx, fy, NULL, NULL, NULL);
    lbm_step(&t.g);
    *ratio_walls = fabs(fx[0] + fx[1] + fx[2] - t.g.wall_force[0]) / fabs(t.g.wall_force[0]) +
                   fabs(fy[0] + fy[1] + fy[2] - t.g.wall_force[1]) / fabs(t.g.wall_force[0]);
    free(uin);
    free(rho);
    free(ux);
    free(lab);
    tg_free(&t);
    return cd;
}

/* Couette flow between two walls moving in opposite directions (labels 0, 1 with their
   own velocities -U, +U): u(y) = U (2 y'/H - 1), exact to round-off; the shear force
   on each wall, rho nu (2U/H) per unit length (against its motion), from
   lbm_obstacle_forces. */
static void obstacle_couette(void) {
    tgrid t;
    int H = 16, nx = 5, ny = H + 2, y, x, st;
    double U = 0.04, tau = 0.9, nu = (tau - 0.5) / 3, *prof = (double *)malloc((size_t)ny * sizeof(double));
    double emax = 0, fa = 2 * U / H * nu * nx, keep;
    lbm_real fx[2], fy[2], tq[2], px[2] = {0, 0}, py[2] = {0, 0};
    lbm_real wx[2], wy[2] = {0, 0};
    int *lab = (int *)malloc(lbm_cells(nx, ny) * sizeof(int));
    wx[0] = (lbm_real)-U;
    wx[1] = (lbm_real)U;
    tg_make(&t, nx, ny, 1);
    tg_walls(&t, LBM_MOVING_WALL);
    for (x = 0; x < nx; ++x) t.type[x] = LBM_MOVING_WALL; /* both walls move */
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) lab[x + nx * y] = y == 0 ? 0 : y == ny - 1 ? 1 : -1;
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.obstacle = lab;
    t.g.n_obstacles = 2;
    t.g.obstacle_ux = wx;
    t.g.obstacle_uy = wy;
    t.g.u_wall[0] = (lbm_real)0.3; /* ignored: the labels' velocities win */
    CHECK(lbm_check(&t.g, NULL) == LBM_OK, "labelled moving walls pass lbm_check");
    lbm_init_uniform(&t.g, 1, 0, 0);
    st = run_steady(&t.g, 2, 1e-15 * U, 2000, 400000, prof);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    for (y = 1; y <= H; ++y) {
        double d = fabs(prof[y] - U * (2 * (y - 0.5) / H - 1));
        if (d > emax) emax = d;
    }
    py[1] = ny - 1;
    st = lbm_obstacle_forces(&t.g, fx, fy, tq, px, py);
    printf("  couette, walls at -U and +U (U = %.2f, H = %d, TRT tau = %.1f): max |u - U(2y/H - 1)| / U = %.2e;"
           " wall forces %.6e, %.6e vs -+rho nu 2U/H nx = %.6e\n", U, H, tau, emax / U, fx[0], fx[1], fa);
    CHECK(st == LBM_OK, "obstacle forces: %s", lbm_status_message(st));
    CHECK(emax / U < 1e-12, "two-wall Couette profile error %.3g", emax / U);
    CHECK_REL(fx[0], fa, 1e-6, "bottom wall dragged along +x");
    CHECK_REL(fx[1], -fa, 1e-6, "top wall dragged along -x");
    CHECK(fabs(fy[0] + fy[1]) < 1e-9 * fa, "no net normal force");
    {   /* a bad label or a NaN torque point is refused and leaves the outputs alone */
        keep = fx[0];
        px[1] = (lbm_real)NAN;
        CHECK(lbm_obstacle_forces(&t.g, fx, fy, tq, px, py) == LBM_ERR_NON_FINITE && fx[0] == keep,
              "NaN torque point refused, outputs unchanged");
        px[1] = 0;
        lab[3] = 5;
        CHECK(lbm_obstacle_forces(&t.g, fx, fy, NULL, NULL, NULL) == LBM_ERR_INVALID_ARGUMENT && fx[0] == keep,
              "label out of range refused, outputs unchanged");
        CHECK(lbm_check(&t.g, NULL) == LBM_ERR_INVALID_ARGUMENT, "lbm_check finds the bad label");
        lab[3] = 0;
    }
    free(lab);
    free(prof);
    tg_free(&t);
}

/* A fixed bounce-back disk (staircase) in a periodic L x L box, solid fraction 0.05,
   driven by a body force: drag F / (mu U) from lbm_obstacle_forces against Sangani and
   Acrivos (1982) (the formula of psm_array), U the superficial velocity (total fluid
   momentum / box area). Also the force balance: disk force = body force on the fluid. */
static double bb_array(int L, double *balance, int *status) {
    tgrid t;
    size_t n = (size_t)L * L, c;
    double phi = 0.05, R = L * sqrt(phi / PI), X = 0.5 * L - 0.3, Y = 0.5 * L + 0.2, tau = 1.0, nu = (tau - 0.5) / 3;
    double Fb = 1e-6 * 32.0 / L * 32.0 / L, U = 0, nfl = 0, K, Ksa;
    lbm_real fx, fy;
    long steps = (long)(3.0 * L * L / nu), k;
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    int *lab = (int *)malloc(n * sizeof(int)), x, y, st = LBM_OK;
    tg_make(&t, L, L, 1);
    for (y = 0; y < L; ++y)
        for (x = 0; x < L; ++x) {
            c = (size_t)x + (size_t)L * y;
            lab[c] = -1;
            if ((x - X) * (x - X) + (y - Y) * (y - Y) <= R * R) {
                t.type[c] = LBM_SOLID;
                lab[c] = 0;
            } else {
                nfl += 1;
            }
        }
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.force[0] = (lbm_real)Fb;
    t.g.obstacle = lab;
    t.g.n_obstacles = 1;
    lbm_init_uniform(&t.g, 1, 0, 0);
    for (k = 0; k < steps && st == LBM_OK; ++k) st = lbm_step(&t.g);
    *status = st;
    lbm_moments(&t.g, NULL, ux, NULL);
    for (c = 0; c < n; ++c) U += ux[c]; /* 0 in solid cells */
    U /= (double)n;
    /* the steady state keeps a period-2 (checkerboard) wiggle of ~1e-5 relative in the
       exchanged momentum: average two consecutive steps */
    lbm_obstacle_forces(&t.g, &fx, &fy, NULL, NULL, NULL);
    if (lbm_step(&t.g) == LBM_OK) {
        lbm_real fx2, fy2;
        lbm_obstacle_forces(&t.g, &fx2, &fy2, NULL, NULL, NULL);
        fx = (lbm_real)0.5 * (fx + fx2);
        fy = (lbm_real)0.5 * (fy + fy2);
    }
    *balance = fabs(fx - Fb * nfl) / (Fb * nfl) + fabs(fy) / (Fb * nfl);
    K = Fb * (double)n / (nu * U); /* F = g L^2, as in psm_array */
    Ksa = 4 * PI / (-0.5 * log(phi) - 0.738 + phi - 0.887 * phi * phi + 2.039 * phi * phi * phi);
    free(ux);
    free(lab);
    tg_free(&t);
    return K / Ksa - 1;
}

static void test_obstacles(void) {
    const int Ls[3] = {16, 32, 48};
    double cd, cl, sum, e[3], bal, cd_ref = 5.57953523384, cl_ref = 0.010618948146;
    long steps;
    int k, st;
    obstacle_couette();
    cd = schaefer_turek(10, &cl, &sum, &steps, &st);
    printf("  schaefer-turek 2D-1 (Re 20), D = 10 cells, %ld steps: c_D = %.4f (ref %.4f, %+.2f%%),"
           " c_L = %.4f (ref %.4f); |sum over obstacles - wall_force| / |wall_force| = %.1e\n",
           steps, cd, cd_ref, 100 * (cd / cd_ref - 1), cl, cl_ref, sum);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    CHECK(sum < 1e-12, "per-obstacle forces add up to the step's wall force: %.3g", sum);
    CHECK_REL(cd, cd_ref, 0.05, "Schaefer-Turek c_D at D = 10 within 5 %");
    for (k = 0; k < 3; ++k) {
        e[k] = bb_array(Ls[k], &bal, &st);
        printf("  bounce-back disk, periodic array phi=0.05, TRT tau=1, L=%d (R=%.2f): drag / Sangani-Acrivos - 1"
               " = %+.4f, force balance %.1e\n", Ls[k], Ls[k] * sqrt(0.05 / PI), e[k], bal);
        CHECK(st == LBM_OK, "%s", lbm_status_message(st));
        CHECK(bal < 1e-9, "disk force balances the body force: %.3g", bal);
    }
    CHECK(fabs(e[2]) < fabs(e[0]) && fabs(e[2]) < 0.02, "bounce-back drag converges to Sangani-Acrivos: %.3g %.3g %.3g",
          e[0], e[1], e[2]);
}

/* ---- y edges: the transposed channel ---------------------------------------------- */

/* A channel with an obstacle, inlet of kind k_in, outlet of kind k_out, force-driven when
   forced; run along x (walls rows y = 0, ny - 1; edges left / right) or, transposed,
   along y (walls columns x = 0, nx - 1; edges bottom / top). Returns the status; fills
   the stream-wise velocity us, cross velocity uc and rho per (s, c) = (stream-wise,
   cross) cell, and the mass budget error relative to the mass. */
static int channel_xy(int along_y, int k_in, int k_out, int forced, int steps, double *us, double *uc,
                      double *rho_sc, double *budget, double *flux) {
    tgrid t;
    int H = 12, L = 41, nc = H + 2, nx = along_y ? nc : L, ny = along_y ? L : nc, s, st = LBM_OK, a, b;
    double tau = 0.7, nu = (tau - 0.5) / 3, umax = 0.03, m0, m1, o0, o1;
    size_t n = lbm_cells(nx, ny);
    lbm_real *uin = (lbm_real *)calloc((size_t)nc, sizeof(lbm_real)), *r = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real)), *uy = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_edge *ein, *eout;
    tg_make(&t, nx, ny, 1);
    for (a = 0; a < L; ++a) { /* walls along the stream */
        size_t c0 = along_y ? (size_t)nx * a : (size_t)a, c1 = along_y ? (size_t)nx * a + nx - 1 : (size_t)a + (size_t)nx * (ny - 1);
        t.type[c0] = t.type[c1] = LBM_SOLID;
    }
    t.type[along_y ? 5 + (size_t)nx * 20 : 20 + (size_t)nx * 5] = LBM_SOLID; /* an obstacle, off the axis */
    for (b = 1; b <= H; ++b) uin[b] = (lbm_real)(umax * 4 * (b - 0.5) * (H - b + 0.5) / (H * H));
    t.g.collision = LBM_TRT;
    t.g.tau = (lbm_real)tau;
    t.g.force[along_y ? 1 : 0] = (lbm_real)(forced ? 8 * nu * umax / (H * H) : 0);
    ein = along_y ? &t.g.bottom : &t.g.left;
    eout = along_y ? &t.g.top : &t.g.right;
    ein->kind = k_in;
    eout->kind = k_out;
    ein->rho = (lbm_real)1.0005;
    eout->rho = 1;
    if (along_y) ein->uy_profile = uin;
    else ein->ux_profile = uin;
    lbm_init_uniform(&t.g, 1, 0, 0);
    m0 = grid_mass(&t.g);
    for (s = 0; s < steps && st == LBM_OK; ++s) st = lbm_step(&t.g);
    m1 = grid_mass(&t.g);
    o0 = along_y ? t.g.outflow_y[0] : t.g.outflow[0];
    o1 = along_y ? t.g.outflow_y[1] : t.g.outflow[1];
    *budget = (m1 - (m0 - o0 - o1)) / m0;
    *flux = o1;
    if (along_y) CHECK(t.g.outflow[0] == 0 && t.g.outflow[1] == 0, "no x outflow in a y channel");
    lbm_moments(&t.g, r, ux, uy);
    for (a = 0; a < L; ++a)
        for (b = 0; b < nc; ++b) {
            size_t c = along_y ? (size_t)b + (size_t)nx * a : (size_t)a + (size_t)nx * b, k = (size_t)a * nc + b;
            us[k] = along_y ? uy[c] : ux[c];
            uc[k] = along_y ? ux[c] : uy[c];
            rho_sc[k] = r[c];
        }
    free(uin);
    free(r);
    free(ux);
    free(uy);
    tg_free(&t);
    return st;
}

static void test_y_edges(void) {
    const int kin[3] = {LBM_EDGE_VELOCITY, LBM_EDGE_PRESSURE, LBM_EDGE_PRESSURE};
    const int kout[3] = {LBM_EDGE_PRESSURE, LBM_EDGE_PRESSURE, LBM_EDGE_OUTFLOW};
    const int forced[3] = {0, 0, 1};
    const char *name[3] = {"velocity inlet -> pressure outlet", "pressure inlet -> pressure outlet",
                           "forced, pressure inlet -> open outflow"};
    size_t n = 41 * 14, k;
    double *v[6], bx, by, fxx, fyy;
    int m, i, sx, sy;
    for (i = 0; i < 6; ++i) v[i] = (double *)malloc(n * sizeof(double));
    for (m = 0; m < 3; ++m) {
        double du = 0, dr = 0, umax = 0;
        sx = channel_xy(0, kin[m], kout[m], forced[m], 6000, v[0], v[1], v[2], &bx, &fxx);
        sy = channel_xy(1, kin[m], kout[m], forced[m], 6000, v[3], v[4], v[5], &by, &fyy);
        CHECK(sx == LBM_OK && sy == LBM_OK, "%s: %s / %s", name[m], lbm_status_message(sx), lbm_status_message(sy));
        for (k = 0; k < n; ++k) {
            /* transposing x <-> y maps (ux, uy) to (uy, ux): the cross velocity keeps its sign */
            du = fmax(du, fmax(fabs(v[0][k] - v[3][k]), fabs(v[1][k] - v[4][k])));
            dr = fmax(dr, fabs(v[2][k] - v[5][k]));
            umax = fmax(umax, fabs(v[0][k]));
        }
        printf("  y edges, %s: along y vs along x, max |du| / u_max = %.1e, max |drho| = %.1e;"
               " mass budget %.1e (x) %.1e (y); out-flux %.10g (x) %.10g (y)\n",
               name[m], du / umax, dr, bx, by, fxx, fyy);
        CHECK(du / umax < 1e-10 && dr < 1e-12, "%s: the y channel is the transposed x channel", name[m]);
        CHECK(fabs(by) < 1e-13 && fabs(bx) < 1e-13, "%s: mass budget through the y edges", name[m]);
        CHECK_REL(fyy, fxx, 1e-10, "the same flux leaves through the top edge");
    }
    for (i = 0; i < 6; ++i) free(v[i]);
    {   /* mixing periodic and non-periodic: y edges need periodic x edges */
        tgrid t;
        tg_make(&t, 8, 8, 1);
        lbm_init_uniform(&t.g, 1, 0, 0);
        t.g.bottom.kind = LBM_EDGE_PRESSURE;
        CHECK(lbm_step(&t.g) == LBM_ERR_BAD_EDGE, "one periodic y edge only is refused");
        t.g.top.kind = LBM_EDGE_OUTFLOW;
        t.g.left.kind = t.g.right.kind = LBM_EDGE_OUTFLOW;
        CHECK(lbm_step(&t.g) == LBM_ERR_BAD_EDGE, "non-periodic x and y edges together are refused");
        t.g.left.kind = t.g.right.kind = LBM_EDGE_PERIODIC;
        CHECK(lbm_step(&t.g) == LBM_OK && t.g.steps == 1, "y pressure / outflow edges accepted");
        tg_free(&t);
    }
}

/* lbm_get_stats' mass as a compensated sum: a 2048 x 512 grid (9.4 million populations)
   with every population = fl(0.1): the exact total is 9 nx ny fl(0.1) (one rounding of
   an exact product); a plain double sum in the same order drifts by ~1e-10 relative. */
static void test_mass_sum(void) {
    tgrid t;
    int nx = 2048, ny = 512, i;
    size_t n = lbm_cells(nx, ny), c;
    double exact, plain = 0, m, v = 0.1;
    lbm_stats s;
    tg_make(&t, nx, ny, 0);
    for (c = 0; c < n; ++c) {
        lbm_real f[9];
        for (i = 0; i < 9; ++i) f[i] = (lbm_real)v;
        lbm_set_populations(&t.g, (long)c, f);
    }
    exact = 9.0 * (double)n * (double)(lbm_real)v;
    for (c = 0; c < n; ++c)
        for (i = 0; i < 9; ++i) plain += (double)pop(&t.g, i, c);
    CHECK(lbm_get_stats(&t.g, &s) == LBM_OK, "stats");
    m = s.mass;
    printf("  mass sum over %zu populations of %.1f: lbm_get_stats mass rel. error %.1e, plain sum %.1e\n",
           9 * n, v, (m - exact) / exact, (plain - exact) / exact);
    CHECK_REL(m, exact, 2e-16, "compensated mass");
    CHECK(fabs(plain - exact) > 1000 * fabs(m - exact), "the plain sum is far worse (%.3g)", (plain - exact) / exact);
    tg_free(&t);
}

static int all_finite(const lbm_grid *g) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    int i;
    for (i = 0; i < 9; ++i)
        for (c = 0; c < n; ++c)
            if (!(fabs((double)pop(g, i, c)) < 1e300)) return 0;
    return 1;
}

/* Uniform flow U = 0.2 along x with a small multi-mode perturbation (amplitude 1e-3 in
   uy and rho) on a periodic box at tau = 1/2 + 1e-6. BGK is linearly unstable for
   such advection velocities as tau -> 1/2 (it fails after ~1800 steps here; at
   U <= 0.1 it survives 5000 steps, a double shear layer makes both fail, the
   zero-viscosity flow itself steepening); TRT with Lambda = 1/4 runs on. */
static void test_low_viscosity(void) {
    const int N = 64, steps = 3000;
    size_t n = (size_t)N * N;
    lbm_real *rho = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *ux = (lbm_real *)malloc(n * sizeof(lbm_real));
    lbm_real *uy = (lbm_real *)malloc(n * sizeof(lbm_real));
    int m, fail_step[2] = {-1, -1}, status[2] = {0, 0};
    double umax[2] = {0, 0}, U = 0.2;
    for (m = 0; m < 2; ++m) {
        tgrid t;
        int x, y, s, st = LBM_OK, k;
        lbm_stats sts;
        tg_make(&t, N, N, 0);
        t.g.collision = m ? LBM_TRT : LBM_BGK;
        t.g.tau = (lbm_real)(0.5 + 1e-6);
        for (y = 0; y < N; ++y)
            for (x = 0; x < N; ++x) {
                size_t c = (size_t)x + (size_t)N * y;
                double p = 0;
                for (k = 1; k < 32; k += 6) p += sin(2 * PI * k * (x + 2 * y) / N + k);
                ux[c] = (lbm_real)U;
                uy[c] = (lbm_real)(1e-3 * p);
                rho[c] = (lbm_real)(1 + 1e-3 * p);
            }
        lbm_init_equilibrium(&t.g, rho, ux, uy);
        for (s = 0; s < steps; ++s) {
            st = lbm_step(&t.g);
            if (st) break;
        }
        status[m] = st;
        fail_step[m] = st ? s : -1;
        lbm_get_stats(&t.g, &sts);
        umax[m] = sts.u_max;
        CHECK(all_finite(&t.g), "%s: state finite after the run (status %d)", m ? "TRT" : "BGK", st);
        tg_free(&t);
    }
    printf("  tau = 1/2 + 1e-6, uniform flow U = %.2f + perturbation, N = %d: BGK status %d at step %d;"
           " TRT status %d after %d steps, max |u| = %.4f\n",
           U, N, status[0], fail_step[0], status[1], steps, umax[1]);
    CHECK(status[0] == LBM_ERR_UNSTABLE || status[0] == LBM_ERR_NON_FINITE, "BGK failure is a status: %d",
          status[0]);
    CHECK(status[1] == LBM_OK, "TRT runs on: %s", lbm_status_message(status[1]));
    CHECK(umax[1] < 1.1 * U, "TRT stays bounded: max |u| = %.3g", umax[1]);
    free(rho);
    free(ux);
    free(uy);
}

static void test_checks(void) {
    tgrid t;
    lbm_stats s;
    long where;
    double m0, dx = 1e-4, dt = 1e-5, nu = 1.5e-5, tau;
    tg_make(&t, 8, 6, 1);
    lbm_init_uniform(&t.g, 1, (lbm_real)0.05, 0);
    m0 = grid_mass(&t.g);
    t.g.tau = (lbm_real)0.5;
    CHECK(lbm_step(&t.g) == LBM_ERR_BAD_TAU, "tau = 1/2 refused");
    t.g.tau = (lbm_real)0.3;
    CHECK(lbm_step(&t.g) == LBM_ERR_BAD_TAU, "tau < 1/2 refused");
    t.g.tau = (lbm_real)NAN;
    CHECK(lbm_step(&t.g) == LBM_ERR_BAD_TAU, "tau NaN refused");
    CHECK(t.g.steps == 0 && grid_mass(&t.g) == m0, "refused steps change nothing");
    t.g.tau = 1;
    CHECK(lbm_check(&t.g, &where) == LBM_OK, "valid grid passes lbm_check");
    t.type[13] = 7;
    CHECK(lbm_check(&t.g, &where) == LBM_ERR_BAD_CELL_TYPE && where == 13, "bad cell type found at %ld", where);
    t.type[13] = LBM_FLUID;
    set_pop(&t.g, 3, 5, (lbm_real)NAN);
    CHECK(lbm_check(&t.g, &where) == LBM_ERR_NON_FINITE && where == 5, "NaN population found at %ld", where);
    CHECK(lbm_step(&t.g) == LBM_ERR_NON_FINITE, "a step on a NaN state reports it");
    set_pop(&t.g, 3, 5, (lbm_real)(1.0 / 9.0));
    t.g.left.kind = LBM_EDGE_OUTFLOW;
    CHECK(lbm_step(&t.g) == LBM_ERR_BAD_EDGE, "one periodic edge only is refused");
    t.g.left.kind = LBM_EDGE_PERIODIC;
    set_pop(&t.g, 0, 9, -5);
    CHECK(lbm_step(&t.g) == LBM_ERR_UNSTABLE, "negative density reported");
    set_pop(&t.g, 0, 9, (lbm_real)(4.0 / 9.0));
    lbm_init_uniform(&t.g, 1, (lbm_real)0.05, 0);
    CHECK(lbm_get_stats(&t.g, &s) == LBM_OK, "stats");
    CHECK_REL(s.u_max, 0.05, 1e-12, "stats max |u|");
    CHECK_REL(s.mach, 0.05 * sqrt(3.0), 1e-12, "stats Mach number");
    CHECK_REL(s.nu, 1.0 / 6.0, 1e-15, "stats nu");
    CHECK_REL(s.mass, 48.0, 1e-14, "stats mass");
    tau = lbm_tau_from_nu(nu, dx, dt);
    CHECK_REL(tau, 0.5 + 3 * nu * dt / (dx * dx), 1e-15, "tau from nu");
    CHECK_REL(lbm_nu_from_tau(tau, dx, dt), nu, 1e-14, "nu from tau round trip");
    CHECK_REL(lbm_dt_from_tau(nu, dx, tau), dt, 1e-14, "dt from tau");
    CHECK_REL(lbm_to_lattice_velocity(2.0, dx, dt), 0.2, 1e-15, "velocity to lattice");
    CHECK_REL(lbm_to_lattice_accel(9.81, dx, dt), 9.81e-6, 1e-14, "acceleration to lattice");
    CHECK(strncmp(lbm_status_message(LBM_ERR_UNSTABLE), "LBM_ERR_UNSTABLE", 16) == 0, "status text");
    {   /* the work block, counted by hand: 9 population arrays of n reals rounded up to
           64 bytes plus a 448-byte pad each, 3 per-cell arrays of reals, a byte per cell
           and a byte per row, 6 max(nx, ny) reals, each rounded up to 64 */
        size_t n = 12, arr = (n * sizeof(lbm_real) + 63) / 64 * 64, edge = (24 * sizeof(lbm_real) + 63) / 64 * 64;
        CHECK(lbm_work_bytes(0, 5) == 0 && lbm_work_bytes(3, -4) == 0 &&
                  lbm_work_bytes(3, 4) == 9 * (arr + 448) + 3 * arr + 64 + 64 + edge,
              "work block sizes: %zu", lbm_work_bytes(3, 4));
        CHECK(lbm_work_bytes(2147483647, 2147483647) == 0 && lbm_cells(2147483647, 2147483647) == 0,
              "a grid too large for size_t: 0, not a wrapped size");
    }
    {
        lbm_real feq[9];
        double r = 0, jx = 0;
        int i;
        lbm_equilibrium((lbm_real)1.2, (lbm_real)0.1, (lbm_real)-0.05, feq);
        for (i = 0; i < 9; ++i) {
            r += feq[i];
            jx += lbm_cx(i) * feq[i];
            CHECK(lbm_opposite(lbm_opposite(i)) == i && lbm_cx(lbm_opposite(i)) == -lbm_cx(i), "opposites");
        }
        CHECK_REL(r, 1.2, 1e-15, "equilibrium density");
        CHECK_REL(jx, 0.12, 1e-14, "equilibrium momentum");
    }
    tg_free(&t);
}

/* lbm_units_check against the numbers worked by hand: air-like nu = 1.5e-5 m^2/s,
   dx = 1e-4 m, dt = 1e-5 s: tau = 1/2 + 3 nu dt / dx^2 = 0.545; u_max = 1 m/s:
   u_lattice = 0.1, Ma = 0.1 sqrt(3) = 0.17321. */
static void test_units_check(void) {
    lbm_units u, keep;
    int st;
    st = lbm_units_check(1.5e-5, 1e-4, 1e-5, 1.0, 0.2, &u);
    CHECK(st == LBM_OK, "air cell: %s", lbm_status_message(st));
    CHECK_NEAR(u.tau, 0.545, 1e-14, "tau");
    CHECK_NEAR(u.u_lattice, 0.1, 1e-15, "lattice velocity");
    CHECK_NEAR(u.mach, 0.1 * sqrt(3.0), 1e-15, "Mach number");
    printf("  units: nu 1.5e-5, dx 1e-4, dt 1e-5, u_max 1: tau %.15f, u_lattice %.15f, Ma %.15f\n", u.tau, u.u_lattice,
           u.mach);
    st = lbm_units_check(1.5e-5, 1e-4, 1e-5, 1.0, 0.1, &u);
    CHECK(st == LBM_ERR_MACH && fabs(u.mach - 0.17320508) < 1e-8, "Ma 0.173 > 0.1 refused, still reported: %s, %g",
          lbm_status_message(st), u.mach);
    st = lbm_units_check(1e-300, 1e-4, 1e-5, 0.0, 0.1, &u);
    CHECK(st == LBM_ERR_BAD_TAU && u.tau == 0.5, "nu -> 0: tau = 1/2 refused (%s, tau %.17g)", lbm_status_message(st), u.tau);
    keep = u;
    CHECK(lbm_units_check(1.5e-5, 0, 1e-5, 1, 0.1, &u) == LBM_ERR_INVALID_ARGUMENT, "dx = 0");
    CHECK(lbm_units_check(1.5e-5, 1e-4, 1e-5, NAN, 0.1, &u) == LBM_ERR_INVALID_ARGUMENT, "u_max NaN");
    CHECK(lbm_units_check(1.5e-5, 1e-4, 1e-5, 1, 0.1, NULL) == LBM_ERR_INVALID_ARGUMENT, "no output");
    CHECK(memcmp(&u, &keep, sizeof u) == 0, "a refused call leaves the output as it was");
}

/* the status's name (the text before the colon of lbm_status_message) */
static const char *sname(int st) {
    static char buf[12][40];
    static int k;
    const char *m = lbm_status_message(st);
    size_t i = 0;
    char *b = buf[k = (k + 1) % 12];
    while (m[i] && m[i] != ':' && i + 1 < sizeof buf[0]) {
        b[i] = m[i];
        ++i;
    }
    b[i] = 0;
    return b;
}

/* ---- refusals: every fault gets a status, nothing written (issue 10) ------------------ */

/* a copy of the state (f) and the budgets, to see that a refused call changed nothing */
typedef struct snap {
    lbm_real *f;
    size_t n;
    double outflow[2], outflow_y[2], added, removed;
    long steps;
} snap;
static void snap_take(snap *s, const lbm_grid *g) {
    size_t c;
    s->n = lbm_cells(g->nx, g->ny);
    s->f = (lbm_real *)malloc(9 * s->n * sizeof(lbm_real));
    for (c = 0; c < s->n; ++c) lbm_populations(g, (long)c, s->f + 9 * c);
    memcpy(s->outflow, g->outflow, sizeof s->outflow);
    memcpy(s->outflow_y, g->outflow_y, sizeof s->outflow_y);
    s->added = g->added;
    s->removed = g->removed;
    s->steps = g->steps;
}
static int snap_same(const snap *s, const lbm_grid *g) {
    size_t c;
    for (c = 0; c < s->n; ++c) {
        lbm_real f[9];
        lbm_populations(g, (long)c, f);
        if (memcmp(s->f + 9 * c, f, sizeof f)) return 0;
    }
    return memcmp(s->outflow, g->outflow, sizeof s->outflow) == 0 && memcmp(s->outflow_y, g->outflow_y, sizeof s->outflow_y) == 0 &&
           s->added == g->added && s->removed == g->removed && s->steps == g->steps;
}
static void snap_free(snap *s) { free(s->f); }

/* every population finite */
static int state_finite(const lbm_grid *g) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    int i;
    for (i = 0; i < 9; ++i)
        for (c = 0; c < n; ++c)
            if (!(fabs((double)pop(g, i, c)) <= DBL_MAX)) return 0;
    return 1;
}

/* One PSM disk (R = 5) on a 32 x 32 periodic box, mapped, then its position, velocity
   or spin made NaN, or its velocity finite but so large that the solid term's
   equilibrium overflows: the step must refuse (the stability flags are taken after
   the solid term), leaving the state, the budgets and the disk's force alone. */
static void refuse_psm(void) {
    static const char *const what[5] = {"x NaN", "y NaN", "vx NaN", "omega NaN", "vx 1e200"};
    int k;
    for (k = 0; k < 5; ++k) {
        tgrid t;
        lbm_real frac[32 * 32], X = 16, Y = 16, R = 5, vx = 0, vy = 0, om = 0, fx = 123, fy = 456, tq = 789;
        int owner[32 * 32], st;
        lbm_disks d = lbm_default_disks();
        snap s;
        d.n = 1; d.x = &X; d.y = &Y; d.r = &R; d.vx = &vx; d.vy = &vy; d.omega = &om;
        d.fx = &fx; d.fy = &fy; d.torque = &tq;
        tg_make(&t, 32, 32, 1);
        t.g.collision = LBM_TRT;
        lbm_init_uniform(&t.g, 1, 0, 0);
        CHECK(lbm_psm_map(&t.g, &d, t.type, frac, owner) == LBM_OK, "map");
        CHECK(lbm_step(&t.g) == LBM_OK && fx != 123, "a valid step writes the disk's force");
        fx = 123; fy = 456; tq = 789;
        if (k == 0) X = (lbm_real)NAN;
        if (k == 1) Y = (lbm_real)NAN;
        if (k == 2) vx = (lbm_real)NAN;
        if (k == 3) om = (lbm_real)NAN;
        if (k == 4) vx = (lbm_real)1e200;
        snap_take(&s, &t.g);
        st = lbm_step(&t.g);
        CHECK(st == LBM_ERR_NON_FINITE, "PSM disk %s: lbm_step %s", what[k], lbm_status_message(st));
        CHECK(snap_same(&s, &t.g) && state_finite(&t.g) && fx == 123 && fy == 456 && tq == 789,
              "PSM disk %s: state, budgets and the disk's force left alone", what[k]);
        printf("  refusal: PSM disk %-8s after lbm_psm_map -> %s, state and force untouched\n", what[k], sname(st));
        snap_free(&s);
        tg_free(&t);
    }
    {   /* a partial cell whose owner or fraction is not valid (set by hand) */
        tgrid t;
        lbm_real frac[16 * 16], X = 8, Y = 8, R = 3, fx, fy, tq;
        int owner[16 * 16], st1, st2, st3;
        lbm_disks d = lbm_default_disks();
        d.n = 1; d.x = &X; d.y = &Y; d.r = &R; d.fx = &fx; d.fy = &fy; d.torque = &tq;
        tg_make(&t, 16, 16, 1);
        lbm_init_uniform(&t.g, 1, 0, 0);
        lbm_psm_map(&t.g, &d, t.type, frac, owner);
        owner[8 + 16 * 8] = 3;
        st1 = lbm_step(&t.g);
        owner[8 + 16 * 8] = 0;
        frac[8 + 16 * 8] = (lbm_real)1.5;
        st2 = lbm_step(&t.g);
        frac[8 + 16 * 8] = 1;
        d.n = -1;
        st3 = lbm_psm_map(&t.g, &d, t.type, frac, owner);
        CHECK(st1 == LBM_ERR_BAD_CELL_TYPE && st2 == LBM_ERR_BAD_CELL_TYPE && st3 == LBM_ERR_INVALID_ARGUMENT &&
              t.g.steps == 0, "partial cell with owner 3 of 1 disk: %s; fraction 1.5: %s; psm_map of -1 disks: %s",
              lbm_status_message(st1), lbm_status_message(st2), lbm_status_message(st3));
        tg_free(&t);
    }
    {   /* a disk centred at 1e300 on a periodic box of 33 cells lands on its image at
           1e300 mod 33 (computed exactly by fmod): the same fractions */
        tgrid t;
        lbm_real frac[33 * 20], frac2[33 * 20], X = (lbm_real)1e300, Y = 10, R = 4, fx, fy, tq;
        int owner[33 * 20], st;
        double area = 0;
        size_t c;
        lbm_disks d = lbm_default_disks();
        d.n = 1; d.x = &X; d.y = &Y; d.r = &R; d.fx = &fx; d.fy = &fy; d.torque = &tq;
        tg_make(&t, 33, 20, 1);
        st = lbm_psm_map(&t.g, &d, t.type, frac, owner);
        X = (lbm_real)fmod(1e300, 33.0);
        lbm_psm_map(&t.g, &d, t.type, frac2, owner);
        for (c = 0; c < 33 * 20; ++c) area += frac[c];
        CHECK(st == LBM_OK && memcmp(frac, frac2, sizeof frac) == 0 && fabs(area - PI * 16) < 0.02 * PI * 16,
              "disk at x = 1e300, periodic 33 cells: %s, area %g (pi R^2 = %g)", lbm_status_message(st), area, PI * 16);
        tg_free(&t);
    }
}

/* A cell whose pulled populations hold f_1 = 1e305 and f_3 = -1e305 + 1e300: density
   ~1e300 > 0 and |u|^2 ~ 4e10 look harmless, but the equilibrium rho (c.u)^2 overflows
   and the step's result would be infinite. Once in the fast kernel (no cell types),
   once in the per-cell path (the cell beside a wall): refused, state untouched. */
static void refuse_overflow(void) {
    int k;
    for (k = 0; k < 2; ++k) {
        tgrid t;
        snap s;
        int st, x = 8, y = 8;
        tg_make(&t, 16, 16, k);
        if (k) t.type[x + 16 * (y + 1)] = LBM_SOLID;
        lbm_init_uniform(&t.g, 1, 0, 0);
        set_pop(&t.g, 1, (size_t)((x - 1) + 16 * y), (lbm_real)1e305); /* pulled by (x, y) along c_1 */
        set_pop(&t.g, 3, (size_t)((x + 1) + 16 * y), (lbm_real)(-1e305 + 1e300));
        snap_take(&s, &t.g);
        st = lbm_step(&t.g);
        CHECK(st == LBM_ERR_NON_FINITE && snap_same(&s, &t.g), "%s: lbm_step %s",
              k ? "per-cell path" : "fast kernel", lbm_status_message(st));
        printf("  refusal: a cell whose equilibrium overflows (%s) -> %s, state untouched\n",
               k ? "per-cell path" : "fast kernel", sname(st));
        snap_free(&s);
        tg_free(&t);
    }
}

/* Cell types outside the enum: lbm_step must not act on them (they used to pass as
   resting solids); refused with the state untouched. */
static void refuse_cell_type(void) {
    static const unsigned char bad[3] = {LBM__N_TYPES, 7, 200};
    int k;
    for (k = 0; k < 3; ++k) {
        tgrid t;
        snap s;
        int st;
        tg_make(&t, 16, 16, 1);
        lbm_init_uniform(&t.g, 1, (lbm_real)0.01, 0);
        t.type[40] = bad[k];
        snap_take(&s, &t.g);
        st = lbm_step(&t.g);
        CHECK(st == LBM_ERR_BAD_CELL_TYPE && snap_same(&s, &t.g), "cell type %d: lbm_step %s", bad[k], lbm_status_message(st));
        printf("  refusal: cell type %3d in the grid -> lbm_step %s, state untouched\n", bad[k], sname(st));
        snap_free(&s);
        tg_free(&t);
    }
}

/* lbm_init_uniform / lbm_init_equilibrium with a density that is NaN, infinite, <= 0
   or subnormal (its equilibrium rounds to nothing), a NaN velocity, or a velocity whose
   equilibrium overflows: refused, the state as it was. */
static void refuse_init(void) {
    static const double rho[8] = {NAN, -1, 0, HUGE_VAL, 4.9406564584124654e-324, 1, 1, 1};
    static const double ux[8] = {0, 0, 0, 0, 0, NAN, 1e200, HUGE_VAL};
    static const int want[8] = {LBM_ERR_NON_FINITE, LBM_ERR_INVALID_ARGUMENT, LBM_ERR_INVALID_ARGUMENT,
                                LBM_ERR_NON_FINITE, LBM_ERR_INVALID_ARGUMENT, LBM_ERR_NON_FINITE,
                                LBM_ERR_NON_FINITE, LBM_ERR_NON_FINITE};
    int k;
    for (k = 0; k < 8; ++k) {
        tgrid t;
        snap s;
        int st, st2;
        lbm_real r[64], u[64];
        size_t c;
        tg_make(&t, 8, 8, 0);
        lbm_init_uniform(&t.g, 1, 0, 0);
        snap_take(&s, &t.g);
        st = lbm_init_uniform(&t.g, (lbm_real)rho[k], (lbm_real)ux[k], 0);
        for (c = 0; c < 64; ++c) {
            r[c] = 1;
            u[c] = 0;
        }
        r[37] = (lbm_real)rho[k];
        u[37] = (lbm_real)ux[k];
        st2 = lbm_init_equilibrium(&t.g, r, u, NULL);
        CHECK(st == want[k] && st2 == want[k] && snap_same(&s, &t.g), "init rho %g, ux %g: %s / %s", rho[k], ux[k],
              lbm_status_message(st), lbm_status_message(st2));
        printf("  refusal: lbm_init_* rho %-9.3g ux %-9.3g -> %s, state untouched\n", rho[k], ux[k], sname(st));
        snap_free(&s);
        tg_free(&t);
    }
}

/* lbm_add_mass: 1e308 at a cell, twice (the budget g.added would overflow), and in one
   call a cell named three times with 1.7e308 while another takes -1.7e308 in between
   (the budget stays finite, the first cell's f_0 would not): refused, nothing written. */
static void refuse_add_mass(void) {
    tgrid t;
    snap s;
    long cells[6] = {5, 9, 5, 9, 5, 9};
    lbm_real dm[6];
    int st, k;
    tg_make(&t, 8, 8, 0);
    lbm_init_uniform(&t.g, 1, 0, 0);
    dm[0] = (lbm_real)1e308;
    st = lbm_add_mass(&t.g, 1, cells, dm);
    CHECK(st == LBM_OK && state_finite(&t.g), "1e308 once: %s", lbm_status_message(st));
    snap_take(&s, &t.g);
    st = lbm_add_mass(&t.g, 1, cells, dm);
    CHECK(st == LBM_ERR_NON_FINITE && snap_same(&s, &t.g) && t.g.added == s.added, "1e308 twice: %s, added %g",
          lbm_status_message(st), t.g.added);
    printf("  refusal: lbm_add_mass(1e308) twice -> %s the second time, state and g.added untouched\n", sname(st));
    snap_free(&s);
    lbm_init_uniform(&t.g, 1, 0, 0);
    t.g.added = 0;
    for (k = 0; k < 6; ++k) dm[k] = (lbm_real)(k % 2 ? -1.7e308 : 1.7e308);
    snap_take(&s, &t.g);
    st = lbm_add_mass(&t.g, 6, cells, dm);
    CHECK(st == LBM_ERR_NON_FINITE && snap_same(&s, &t.g), "a cell named three times with 1.7e308: %s",
          lbm_status_message(st));
    printf("  refusal: one cell named 3 times with 1.7e308 -> %s, state untouched\n", sname(st));
    snap_free(&s);
    tg_free(&t);
}

/* Parameters and views the step uses: a moving wall's label out of range, only one
   of the labels' velocity arrays, rho_wall <= 0, a pressure edge's NaN tangential
   velocity, a velocity profile entry of 1.5, g.steps at LONG_MAX; and the work block
   missing, short, misaligned, or f moved out of it. */
static void refuse_params(void) {
    tgrid t;
    snap s;
    lbm_real wx[2] = {0, 0}, wy[2] = {0, 0}, prof[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    int lab[12 * 8], x, st[9];
    void *w;
    tg_make(&t, 12, 8, 1);
    for (x = 0; x < 12 * 8; ++x) lab[x] = -1;
    for (x = 0; x < 12; ++x) t.type[x] = t.type[x + 12 * 7] = LBM_MOVING_WALL;
    lbm_init_uniform(&t.g, 1, 0, 0);
    t.g.obstacle = lab;
    t.g.n_obstacles = 2;
    t.g.obstacle_ux = wx;
    t.g.obstacle_uy = wy;
    lab[3] = 5;
    snap_take(&s, &t.g);
    st[0] = lbm_step(&t.g);
    lab[3] = 0;
    t.g.obstacle_uy = NULL;
    st[1] = lbm_step(&t.g);
    t.g.obstacle_uy = wy;
    t.g.rho_wall = 0;
    st[2] = lbm_step(&t.g);
    t.g.rho_wall = 1;
    t.g.left.kind = t.g.right.kind = LBM_EDGE_PRESSURE;
    t.g.left.uy = (lbm_real)NAN;
    st[3] = lbm_step(&t.g);
    t.g.left.uy = 0;
    t.g.left.kind = LBM_EDGE_VELOCITY;
    t.g.left.ux_profile = prof;
    prof[4] = (lbm_real)1.5;
    st[4] = lbm_step(&t.g);
    t.g.left.kind = t.g.right.kind = LBM_EDGE_PERIODIC;
    t.g.steps = LONG_MAX;
    s.steps = LONG_MAX;
    st[5] = lbm_step(&t.g);
    t.g.steps = 0;
    s.steps = 0;
    w = t.g.work;
    t.g.work = NULL;
    st[6] = lbm_step(&t.g);
    t.g.work = w;
    t.g.work_bytes -= 1;
    st[7] = lbm_step(&t.g);
    t.g.work_bytes += 1;
    t.g.work = (unsigned char *)w + 4;
    st[8] = lbm_step(&t.g);
    t.g.work = w;
    CHECK(st[0] == LBM_ERR_INVALID_ARGUMENT, "moving wall label 5 of 2: %s", lbm_status_message(st[0]));
    CHECK(st[1] == LBM_ERR_INVALID_ARGUMENT, "obstacle_ux without obstacle_uy: %s", lbm_status_message(st[1]));
    CHECK(st[2] == LBM_ERR_INVALID_ARGUMENT, "rho_wall 0: %s", lbm_status_message(st[2]));
    CHECK(st[3] == LBM_ERR_BAD_EDGE, "pressure edge uy NaN: %s", lbm_status_message(st[3]));
    CHECK(st[4] == LBM_ERR_BAD_EDGE, "velocity profile entry 1.5: %s", lbm_status_message(st[4]));
    CHECK(st[5] == LBM_ERR_CAPACITY, "steps at LONG_MAX: %s", lbm_status_message(st[5]));
    CHECK(st[6] == LBM_ERR_WORK_SIZE && st[7] == LBM_ERR_WORK_SIZE, "work block missing / short: %s / %s",
          lbm_status_message(st[6]), lbm_status_message(st[7]));
    CHECK(st[8] == LBM_ERR_INVALID_ARGUMENT, "work block not aligned to a double: %s", lbm_status_message(st[8]));
    CHECK(snap_same(&s, &t.g) && lbm_step(&t.g) == LBM_OK, "nothing written by the refused steps; then a valid step");
    printf("  refusal: lbm_step with a moving wall's label 5 of 2 -> %s, obstacle_ux without _uy -> %s, rho_wall 0 -> %s,\n"
           "           pressure edge uy NaN -> %s, velocity profile entry 1.5 -> %s, steps LONG_MAX -> %s,\n"
           "           no work block -> %s, one byte short -> %s, misaligned -> %s; nothing written\n",
           sname(st[0]), sname(st[1]), sname(st[2]), sname(st[3]), sname(st[4]), sname(st[5]), sname(st[6]),
           sname(st[7]), sname(st[8]));
    snap_free(&s);
    tg_free(&t);
    {   /* lbm_attach checks the block before writing anything */
        lbm_grid g = lbm_default_grid();
        double *block = (double *)malloc(lbm_work_bytes(8, 8) + 16);
        int a0, a1, a2, a3;
        g.work = NULL;
        g.work_bytes = lbm_work_bytes(8, 8);
        a0 = lbm_attach(&g, 8, 8, NULL);
        g.work = block;
        g.work_bytes = lbm_work_bytes(8, 8) - 1;
        a1 = lbm_attach(&g, 8, 8, NULL);
        g.work = (unsigned char *)block + 4;
        g.work_bytes = lbm_work_bytes(8, 8);
        a2 = lbm_attach(&g, 8, 8, NULL);
        CHECK(a0 == LBM_ERR_WORK_SIZE && a1 == LBM_ERR_WORK_SIZE && a2 == LBM_ERR_INVALID_ARGUMENT && g.nx == 0 &&
              g.type == NULL, "attach: no block %d, short %d, misaligned %d, grid untouched", a0, a1, a2);
        g.work = block;
        a3 = lbm_attach(&g, 8, 8, NULL);
        CHECK(a3 == LBM_OK && g.nx == 8 && lbm_init_uniform(&g, 1, 0, 0) == LBM_OK, "attach in an exact block");
        free(block);
    }
}

static void test_refusals(void) {
    refuse_psm();
    refuse_overflow();
    refuse_cell_type();
    refuse_init();
    refuse_add_mass();
    refuse_params();
}

/* ---- coupling: lbm_release, lbm_sample, lbm_cover_cell ------------------------------ */

/* the cells within R of (X, Y), nearest periodic image on an L x L periodic box */
static int within(int x, int y, double X, double Y, double R, int L) {
    double dx = x - X, dy = y - Y;
    dx -= L * floor(dx / L + 0.5);
    dy -= L * floor(dy / L + 0.5);
    return dx * dx + dy * dy <= R * R;
}

/* lbm_release: the amount spread over the cells within r + reach in proportion to
   1 - eps, counted independently here (nearest image on a periodic box, a disk across
   the edge); the mass budget; too short a list, no fluid in reach, the centre cell as
   the fallback. */
static void coupling_release(void) {
    enum { L = 24 };
    tgrid t;
    lbm_real frac[L * L], X[2] = {(lbm_real)0.3, 12}, Y[2] = {(lbm_real)23.6, (lbm_real)11.6}, R[2] = {(lbm_real)2.5, 3};
    lbm_real amount[2] = {(lbm_real)1e-3, (lbm_real)2e-3}, fx[2], fy[2], tq[2], dm[400];
    long cell[400];
    int owner[L * L], x, y, q, st;
    double before[L * L], ws[2] = {0, 0}, err = 0, m0;
    size_t cap;
    lbm_disks d = lbm_default_disks();
    snap s;
    d.n = 2; d.x = X; d.y = Y; d.r = R; d.fx = fx; d.fy = fy; d.torque = tq;
    tg_make(&t, L, L, 1);
    lbm_init_uniform(&t.g, 1, 0, 0);
    lbm_psm_map(&t.g, &d, t.type, frac, owner);
    m0 = grid_mass(&t.g);
    for (x = 0; x < L * L; ++x) {
        lbm_real f[9];
        lbm_populations(&t.g, x, f);
        before[x] = (double)f[0] + (double)f[1] + (double)f[2] + (double)f[3] + (double)f[4] + (double)f[5] +
                    (double)f[6] + (double)f[7] + (double)f[8];
    }
    for (q = 0; q < 2; ++q)
        for (y = 0; y < L; ++y)
            for (x = 0; x < L; ++x)
                if (within(x, y, X[q], Y[q], R[q] + 1.0, L)) ws[q] += 1 - (double)frac[x + L * y];
    cap = lbm_release_capacity(&t.g, &d, 1);
    CHECK(cap >= 1 && cap <= 400, "capacity %zu", cap);
    st = lbm_release(&t.g, &d, 1, amount, cell, dm, cap);
    CHECK(st == LBM_OK, "release: %s", lbm_status_message(st));
    for (y = 0; y < L; ++y)
        for (x = 0; x < L; ++x) {
            size_t c = (size_t)x + (size_t)L * y;
            double want = 0, got = -before[c];
            int i;
            for (q = 0; q < 2; ++q)
                if (within(x, y, X[q], Y[q], R[q] + 1.0, L)) want += (double)amount[q] * (1 - (double)frac[c]) / ws[q];
            for (i = 0; i < 9; ++i) got += (double)pop(&t.g, i, c);
            if (fabs(got - want) > err) err = fabs(got - want);
        }
    printf("  release: 2 disks (one across the periodic corner): per-cell mass off by %.1e of 1e-3; budget %.1e\n",
           err / 1e-3, (grid_mass(&t.g) - (m0 + t.g.added)) / m0);
    CHECK(err < 1e-15, "each cell gets amount (1 - eps) / sum (1 - eps): off by %.3g", err);
    CHECK_REL(t.g.added, 3e-3, 1e-13, "g.added counts the release");
    CHECK_NEAR(grid_mass(&t.g), m0 + t.g.added, 1e-14 * m0, "mass = initial + added");
    snap_take(&s, &t.g);
    st = lbm_release(&t.g, &d, 1, amount, cell, dm, 10);
    CHECK(st == LBM_ERR_CAPACITY && snap_same(&s, &t.g), "a list of 10: %s, nothing added", lbm_status_message(st));
    amount[0] = (lbm_real)NAN;
    st = lbm_release(&t.g, &d, 1, amount, cell, dm, cap);
    CHECK(st == LBM_ERR_NON_FINITE && snap_same(&s, &t.g), "NaN amount: %s", lbm_status_message(st));
    amount[0] = 0; /* disk 0 releases nothing: its (NaN) centre is not looked at */
    X[0] = (lbm_real)NAN;
    st = lbm_release(&t.g, &d, 1, amount, cell, dm, cap);
    CHECK(st == LBM_OK, "a disk with nothing to release is skipped: %s", lbm_status_message(st));
    snap_free(&s);
    tg_free(&t);
    {   /* no fluid in reach; then only the covered centre cell: the fallback */
        tgrid u;
        lbm_real Xc = 8, Yc = 8, Rc = 3, a = (lbm_real)1e-2, f1, f2, f3, fr[16 * 16];
        int ow[16 * 16], i;
        double rho_before, rho_after = 0;
        size_t c, centre = 8 + 16 * 8;
        lbm_disks e = lbm_default_disks();
        e.n = 1; e.x = &Xc; e.y = &Yc; e.r = &Rc; e.fx = &f1; e.fy = &f2; e.torque = &f3;
        tg_make(&u, 16, 16, 1);
        for (c = 0; c < 256; ++c) u.type[c] = LBM_SOLID;
        lbm_init_uniform(&u.g, 1, 0, 0);
        snap_take(&s, &u.g);
        st = lbm_release(&u.g, &e, 0, &a, cell, dm, 400);
        CHECK(st == LBM_ERR_NO_FLUID && snap_same(&s, &u.g), "all solid: %s", lbm_status_message(st));
        snap_free(&s);
        /* fluid only where the disk covers the cell completely (fraction 1): every cell
           within r is either solid or fully covered, so the centre cell takes it all */
        for (y = 0; y < 16; ++y)
            for (x = 0; x < 16; ++x) {
                double r2 = (x - 8.0) * (x - 8.0) + (y - 8.0) * (y - 8.0);
                u.type[x + 16 * y] = r2 <= 2.3 * 2.3 || r2 > 3.1 * 3.1 ? LBM_FLUID : LBM_SOLID;
            }
        lbm_init_uniform(&u.g, 1, 0, 0);
        lbm_psm_map(&u.g, &e, u.type, fr, ow);
        rho_before = 0;
        for (i = 0; i < 9; ++i) rho_before += (double)pop(&u.g, i, centre);
        st = lbm_release(&u.g, &e, 0, &a, cell, dm, 400);
        for (i = 0; i < 9; ++i) rho_after += (double)pop(&u.g, i, centre);
        CHECK(st == LBM_OK && fr[centre] == 1 && fabs(rho_after - rho_before - 1e-2) < 1e-15,
              "fallback to the covered centre cell: %s, got %.17g", lbm_status_message(st), rho_after - rho_before);
        tg_free(&u);
    }
}

/* lbm_sample on a linear density rho = 1 + 0.01 x (uncovered cells: weights 1, and a
   neighbourhood symmetric about a disk centred on a cell): the mean excess is 0.01 X;
   inactive disks get 0. */
static void coupling_sample(void) {
    enum { L = 32 };
    tgrid t;
    lbm_real r[L * L], X[2] = {12, 20}, Y[2] = {10, 16}, R[2] = {(lbm_real)1.5, 2}, ex[2] = {-1, -1};
    unsigned char active[2] = {1, 0};
    int x, y, st;
    lbm_disks d = lbm_default_disks();
    d.n = 2; d.x = X; d.y = Y; d.r = R;
    tg_make(&t, L, L, 1);
    for (y = 0; y < L; ++y)
        for (x = 0; x < L; ++x) r[x + L * y] = (lbm_real)(1 + 0.01 * x);
    lbm_init_equilibrium(&t.g, r, NULL, NULL);
    st = lbm_sample(&t.g, &d, 1, 1, active, ex);
    printf("  sample: linear density, disk at x = 12: mean excess %.17g (0.12), inactive disk %g\n", (double)ex[0],
           (double)ex[1]);
    CHECK(st == LBM_OK && fabs(ex[0] - 0.12) < 1e-15 && ex[1] == 0, "sample: %s, %.17g, %g", lbm_status_message(st),
          (double)ex[0], (double)ex[1]);
    st = lbm_sample(&t.g, &d, 1, 1, NULL, ex);
    CHECK(st == LBM_OK && fabs(ex[1] - 0.20) < 1e-15, "all active: %.17g", (double)ex[1]);
    X[1] = (lbm_real)HUGE_VAL;
    ex[0] = 7;
    st = lbm_sample(&t.g, &d, 1, 1, NULL, ex);
    CHECK(st == LBM_ERR_NON_FINITE && ex[0] == 7, "an infinite centre: %s, nothing written", lbm_status_message(st));
    X[1] = 16;
    st = lbm_sample(&t.g, &d, 1, sizeof(lbm_real) == sizeof(float) ? -(lbm_real)FLT_MAX : -(lbm_real)DBL_MAX, NULL, ex);
    CHECK(st == LBM_ERR_NON_FINITE && ex[0] == 0 && ex[1] == 0,
          "a mean beyond the largest real: %s, every excess 0 (%g, %g)", lbm_status_message(st), (double)ex[0],
          (double)ex[1]);
    tg_free(&t);
}

/* lbm_cover_cell in a closed box (solid walls) under a body force: cells turned solid
   while the flow runs, their excess over rho0 handed to the neighbour: mass =
   initial + added - removed after every cover and step, to round-off. */
static void coupling_cover(void) {
    enum { NX = 20, NY = 12 };
    tgrid t;
    snap s;
    int x, k, st = LBM_OK;
    double m0, worst = 0;
    tg_make(&t, NX, NY, 1);
    tg_walls(&t, LBM_SOLID);
    t.g.collision = LBM_TRT;
    t.g.force[0] = (lbm_real)1e-5;
    lbm_init_uniform(&t.g, 1, 0, 0);
    m0 = grid_mass(&t.g);
    for (k = 0; k < 200 && st == LBM_OK; ++k) st = lbm_step(&t.g);
    for (x = 0; x < NX && st == LBM_OK; ++x) { /* the bottom wall rises by a row */
        st = lbm_cover_cell(&t.g, t.type, x + NX, x + 2 * NX, 1);
        if (st == LBM_OK) st = lbm_step(&t.g);
        worst = fmax(worst, fabs(grid_mass(&t.g) - (m0 + t.g.added - t.g.removed)) / m0);
    }
    printf("  cover: a wall row rises over %d cells: budget mass - (initial + added - removed) %.1e, removed %.6f\n", NX,
           worst, t.g.removed);
    CHECK(st == LBM_OK, "%s", lbm_status_message(st));
    CHECK(worst < 1e-14, "budget with covered cells: %.3g", worst);
    CHECK(t.type[NX + 3] == LBM_SOLID && pop(&t.g, 0, NX + 3) == 0 && t.g.removed > 19 && t.g.removed < 21,
          "covered cells are solid and empty, their mass removed");
    snap_take(&s, &t.g);
    CHECK(lbm_cover_cell(&t.g, t.type, 2 * NX + 1, 2 * NX + 1, 1) == LBM_ERR_INVALID_ARGUMENT &&
              lbm_cover_cell(&t.g, t.type, 2 * NX + 1, NX + 1, 1) == LBM_ERR_INVALID_ARGUMENT &&
              lbm_cover_cell(&t.g, t.type, NX + 1, 2 * NX + 1, 1) == LBM_ERR_INVALID_ARGUMENT &&
              lbm_cover_cell(&t.g, t.type, 2 * NX + 1, 3 * NX + 1, (lbm_real)NAN) == LBM_ERR_NON_FINITE &&
              snap_same(&s, &t.g),
          "cover refused: into itself, into a solid cell, a solid cell, a NaN drop; nothing changed");
    snap_free(&s);
    tg_free(&t);
}

static void test_coupling(void) {
    coupling_release();
    coupling_sample();
    coupling_cover();
    coupling_walk();
    coupling_add_list();
    coupling_keep();
}

/* The defaults clear the structs first. */
static void test_defaults(void) {
    lbm_grid g;
    lbm_edge e;
    lbm_disks d;
    memset(&g, 0x5a, sizeof g);
    g = lbm_default_grid();
    e = lbm_default_edge();
    d = lbm_default_disks();
    CHECK(g.work == NULL && g.work_bytes == 0 && g.nx == 0 && g.type == NULL && g.disks == NULL &&
              g.obstacle == NULL && g.added == 0 && g.removed == 0 && g.steps == 0 && g.tau == 1 && g.magic == 0.25 &&
              g.rho_wall == 1 && g.collision == LBM_BGK && g.left.kind == LBM_EDGE_PERIODIC && g.top.rho == 1,
          "lbm_default_grid");
    CHECK(e.kind == LBM_EDGE_PERIODIC && e.rho == 1 && e.ux == 0 && e.uy == 0 && !e.ux_profile && !e.uy_profile,
          "lbm_default_edge");
    CHECK(d.n == 0 && !d.x && !d.y && !d.r && !d.vx && !d.vy && !d.omega && !d.fx && !d.fy && !d.torque,
          "lbm_default_disks");
}

/* lbm_obstacle_forces against a scan of every cell written here from the formula
   (F_k = sum over links x -> x + c_i into a wall of label k of c_i (2 f_i*(x) -
   6 w_i rho_w c_i.u_w), f from lbm_populations), on random walls (resting and moving,
   labelled or not, porous cells between) of random sizes, x periodic or not, y periodic
   or not, after a few steps; the torque about a point likewise. */
static void test_obstacle_scan(void) {
    unsigned rs = 2024u;
    int trial, bad = 0, n_links = 0;
    double worst = 0;
    for (trial = 0; trial < 48; ++trial) {
        int nx, ny, nob, k, st, x, y, i, dens;
        size_t n, c;
        unsigned char *type;
        int *lab;
        lbm_real ux[4], uy[4], fx[4], fy[4], tq[4], px[4], py[4];
        double rfx[4], rfy[4], rtq[4], scale[4];
        lbm_grid g = lbm_default_grid();
#define OS_RND() (rs = rs * 1103515245u + 12345u, (rs >> 16) & 0x7fffu)
        nx = 3 + (int)(OS_RND() % 45);
        ny = 3 + (int)(OS_RND() % 30);
        nob = 1 + (int)(OS_RND() % 4);
        dens = 1 + (int)(OS_RND() % 30);
        n = (size_t)nx * (size_t)ny;
        type = (unsigned char *)calloc(n, 1);
        lab = (int *)malloc(n * sizeof(int));
        for (c = 0; c < n; ++c) {
            unsigned r = OS_RND() % 100u;
            lab[c] = -1;
            if ((int)r < dens) {
                type[c] = (unsigned char)(r % 3u == 0 ? LBM_MOVING_WALL : LBM_SOLID);
                lab[c] = (int)(OS_RND() % (unsigned)(nob + 1)) - 1;
            } else if (r > 97) {
                type[c] = LBM_POROUS;
            }
        }
        for (k = 0; k < 4; ++k) {
            ux[k] = (lbm_real)(0.01 * k);
            uy[k] = (lbm_real)(-0.005 * k);
            px[k] = (lbm_real)(nx / 2.0 + k);
            py[k] = (lbm_real)(ny / 3.0);
        }
        g.work_bytes = lbm_work_bytes(nx, ny);
        g.work = calloc(1, g.work_bytes);
        if (trial % 3 == 1) {
            g.left.kind = g.right.kind = LBM_EDGE_PRESSURE;
            g.left.rho = (lbm_real)1.001;
            g.right.rho = 1;
        } else if (trial % 3 == 2) {
            g.bottom.kind = LBM_EDGE_PRESSURE;
            g.top.kind = LBM_EDGE_OUTFLOW;
            g.bottom.rho = (lbm_real)1.001;
        }
        st = lbm_attach(&g, nx, ny, type);
        g.obstacle = lab;
        g.n_obstacles = nob;
        if (trial % 2) {
            g.obstacle_ux = ux;
            g.obstacle_uy = uy;
        } else {
            g.u_wall[0] = (lbm_real)0.02;
        }
        g.sigma_all = (lbm_real)0.1;
        g.collision = LBM_TRT;
        g.tau = (lbm_real)0.9;
        g.force[0] = (lbm_real)1e-5;
        if (st == LBM_OK) st = lbm_init_uniform(&g, 1, (lbm_real)0.02, (lbm_real)0.01);
        for (k = 0; k < 5 && st == LBM_OK; ++k) st = lbm_step(&g);
        if (st == LBM_OK) st = lbm_obstacle_forces(&g, fx, fy, tq, px, py);
        for (k = 0; k < nob; ++k) rfx[k] = rfy[k] = rtq[k] = scale[k] = 0;
        for (y = 0; y < ny && st == LBM_OK; ++y)
            for (x = 0; x < nx; ++x) {
                lbm_real f[9];
                int t = type[(size_t)x + (size_t)nx * (size_t)y];
                if (t != LBM_FLUID && t != LBM_POROUS && t != LBM_PARTIAL) continue;
                lbm_populations(&g, (long)x + (long)nx * y, f);
                for (i = 1; i < 9; ++i) {
                    int xs = x + lbm_cx(i), ys = y + lbm_cy(i), ts;
                    double val, wx = 0, wy = 0, rx, ry;
                    size_t s;
                    if ((xs < 0 || xs >= nx) && g.left.kind != LBM_EDGE_PERIODIC) continue;
                    if ((ys < 0 || ys >= ny) && g.bottom.kind != LBM_EDGE_PERIODIC) continue;
                    xs = (xs + nx) % nx;
                    ys = (ys + ny) % ny;
                    s = (size_t)xs + (size_t)nx * (size_t)ys;
                    ts = type[s];
                    if (ts == LBM_FLUID || ts == LBM_POROUS || ts == LBM_PARTIAL || (k = lab[s]) < 0) continue;
                    if (ts == LBM_MOVING_WALL) {
                        wx = g.obstacle_ux ? (double)ux[k] : (double)g.u_wall[0];
                        wy = g.obstacle_uy ? (double)uy[k] : (double)g.u_wall[1];
                    }
                    val = 2 * (double)f[i] - 6 * (double)lbm_weight(i) * (lbm_cx(i) * wx + lbm_cy(i) * wy);
                    rx = x + 0.5 * lbm_cx(i) - (double)px[k];
                    ry = y + 0.5 * lbm_cy(i) - (double)py[k];
                    if (g.left.kind == LBM_EDGE_PERIODIC) rx -= nx * floor(rx / nx + 0.5);
                    if (g.bottom.kind == LBM_EDGE_PERIODIC) ry -= ny * floor(ry / ny + 0.5);
                    rfx[k] += lbm_cx(i) * val;
                    rfy[k] += lbm_cy(i) * val;
                    rtq[k] += rx * lbm_cy(i) * val - ry * lbm_cx(i) * val;
                    scale[k] += fabs(val) * (1 + fabs(rx) + fabs(ry));
                    ++n_links;
                }
            }
        if (st != LBM_OK) bad = 1;
        for (k = 0; k < nob && st == LBM_OK; ++k) {
            double e = fabs((double)fx[k] - rfx[k]) + fabs((double)fy[k] - rfy[k]) + fabs((double)tq[k] - rtq[k]);
            e = scale[k] > 0 ? e / scale[k] : e;
            if (e > worst) worst = e;
        }
        free(type);
        free(lab);
        free(g.work);
#undef OS_RND
    }
    CHECK(!bad && n_links > 1000 && worst < 1e-13,
          "lbm_obstacle_forces = a scan of every cell (48 random wall layouts, %d links): worst %.2e of the sum of |terms|",
          n_links, worst);
}

/* A disk whose box is as wide as the period: each cell takes the image nearest the centre,
   so the fractions of the row through the centre mirror each other and sum to pi r^2. */
static void test_psm_wide_disk(void) {
    tgrid t;
    lbm_real X = (lbm_real)3.5, Y = (lbm_real)3.5, R = (lbm_real)3.4, fx, fy, tq, frac[64];
    int owner[64], i, area = 0;
    double sum = 0, asym = 0;
    lbm_disks d = lbm_default_disks();
    d.n = 1; d.x = &X; d.y = &Y; d.r = &R; d.fx = &fx; d.fy = &fy; d.torque = &tq;
    for (area = 0; area < 2; ++area) {
        tg_make(&t, 8, 8, 1);
        t.g.psm_area = area ? LBM_PSM_AREA_EXACT : LBM_PSM_AREA_SAMPLED;
        CHECK(lbm_psm_map(&t.g, &d, t.type, frac, owner) == LBM_OK, "map of a disk 6.8 wide on a period of 8");
        for (i = 0, sum = 0; i < 64; ++i) sum += t.type[i] == LBM_PARTIAL ? (double)frac[i] : 0;
        for (i = 0, asym = 0; i < 8; ++i) asym = fmax(asym, fabs((double)frac[i + 8 * 3] - (double)frac[7 - i + 8 * 4]));
        CHECK(asym < 1e-6, "fractions mirrored through the centre (%.3g)", asym);
        CHECK(fabs(sum / (PI * 3.4 * 3.4) - 1) < 1e-2, "fractions sum to pi r^2: %.6g", sum);
        tg_free(&t);
    }
}

int main(void) {
    RUN(test_checks);
    RUN(test_couette);
    RUN(test_poiseuille);
    RUN(test_taylor_green);
    RUN(test_pressure);
    RUN(test_outflow_budget);
    RUN(test_sources);
    RUN(test_brinkman);
    RUN(test_psm);
    RUN(test_psm_wide_disk);
    RUN(test_low_viscosity);
    RUN(test_obstacles);
    RUN(test_obstacle_scan);
    RUN(test_y_edges);
    RUN(test_mass_sum);
    RUN(test_units_check);
    RUN(test_defaults);
    RUN(test_refusals);
    RUN(test_coupling);
    RUN(test_inplace);
    RUN(test_psm_update);
    RUN(test_psm_update_drift);
    RUN(test_psm_update_threshold);
    return check_summary();
}
