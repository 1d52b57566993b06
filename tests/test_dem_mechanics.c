/* test_dem_mechanics.c - tests of dem.h's mechanics (disks, bonds, contacts,
   walls, Verlet list, integrator).

   The references are independent of the code under test: the elastic
   constants of the triangular spring lattice (derived in dem.h's doc block
   and re-derived here in closed form), conservation laws, the closed-form
   strength of a single bond, Newton's second law for a block sliding at the
   Coulomb limit, and a brute-force O(n^2) pair search. The regressions at
   the end (sizes, checks skipped, far positions, duplicate bonds, the dt
   limit, overflowing forces) each state what went wrong before.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I. tests/test_dem_mechanics.c -lgsl -lgslcblas -lm
   With -fopenmp, test_threads also runs a crushing sample on 1 and 2
   threads and requires the two to end bit for bit alike (on a machine whose
   cores are shared with other jobs, run it with OMP_WAIT_POLICY=passive:
   threads that spin while they wait are slowed down many times there).
   With the argument "threads" it runs test_threads alone (tests/test_threads.sh
   compares the digests of the serial and the OpenMP builds). */
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>
#include <gsl/gsl_multifit.h>

#include "dem.h"
#include "check.h"
#include "dem_test_util.h"
#ifdef _OPENMP
#include <omp.h>
#endif

#define PI 3.14159265358979323846

/* ---- elastic constants of the bonded triangular lattice ---------------------- */

/* Least-squares u = c0 + c1 x0 + c2 y0 over the interior disks (GSL). */
static void fit_gradient(const double *x0, const double *y0, const double *u, const int *sel, int n,
                         double *dudx, double *dudy) {
    int m = 0, i, k;
    gsl_matrix *X, *cov;
    gsl_vector *yv, *c;
    gsl_multifit_linear_workspace *ws;
    double chi2;
    for (i = 0; i < n; ++i) m += sel[i];
    X = gsl_matrix_alloc((size_t)m, 3); yv = gsl_vector_alloc((size_t)m);
    c = gsl_vector_alloc(3); cov = gsl_matrix_alloc(3, 3);
    ws = gsl_multifit_linear_alloc((size_t)m, 3);
    for (i = 0, k = 0; i < n; ++i) {
        if (!sel[i]) continue;
        gsl_matrix_set(X, (size_t)k, 0, 1); gsl_matrix_set(X, (size_t)k, 1, x0[i]);
        gsl_matrix_set(X, (size_t)k, 2, y0[i]); gsl_vector_set(yv, (size_t)k, u[i]); ++k;
    }
    gsl_multifit_linear(X, yv, c, cov, &chi2, ws);
    *dudx = gsl_vector_get(c, 1); *dudy = gsl_vector_get(c, 2);
    gsl_multifit_linear_free(ws); gsl_matrix_free(X); gsl_matrix_free(cov);
    gsl_vector_free(yv); gsl_vector_free(c);
}

/* Compresses a rows x cols lattice between two frictionless walls by the
   strain eps (top wall velocity-driven, then held), relaxes with local
   damping, and measures, in the interior (the middle half in x and y):
   strains by a least-squares fit of the displacements, and the stress by the
   virial of the bonds, sigma = -(1/A) sum F_j (x) (x_j - x_i), each interior
   disk taking half of each of its six bonds, A = N_disks A_cell. Also the stress from the top wall's force over the width. */
static void elastic_run(double kn, double ks, double kb, double *E, double *nu, double *sxx_rel,
                        double *E_wall, double *f_balance) {
    world w;
    dem_system *s = &w.s;
    int rows = 40, cols = 20, i, k, n, move = 3000, hold = 12000, nbi = 0;
    double *x0, *y0, *ux, *uy, top, H, eps = 1e-3, dt, sxx = 0, syy = 0, exx, eyy, d1, d2, acell;
    int *sel;
    int st0;
    hex_world(&w, rows, cols, 2, 0);
    n = w.np;
    /* room for the bonded pairs (listed too, and skipped while intact) and the wall contacts */
    world_free(&w);
    hex_world(&w, rows, cols, 2, 3 * n + 4 * cols);
    top = 0;
    for (i = 0; i < n; ++i) if (s->p.y[i] + 1 > top) top = s->p.y[i] + 1;
    H = top;
    set_wall(&w, 0, 0, 0, 0, 1);
    set_wall(&w, 1, 0, top, 0, -1);
    s->prm.bond_kn = kn; s->prm.bond_ks = ks; s->prm.bond_kb = kb;
    s->prm.contact_kn = 10 * kn; s->prm.contact_kt = kn;
    s->prm.wall_friction = 0; s->prm.friction = 0;
    s->prm.local_damping = 0.7;
    s->prm.skin = 0.2;
    dt = 0.2 * crit_dt(s);
    x0 = (double *)calloc((size_t)n, sizeof(double)); y0 = (double *)calloc((size_t)n, sizeof(double));
    ux = (double *)calloc((size_t)n, sizeof(double)); uy = (double *)calloc((size_t)n, sizeof(double));
    sel = (int *)calloc((size_t)n, sizeof(int));
    for (i = 0; i < n; ++i) { x0[i] = s->p.x[i]; y0[i] = s->p.y[i]; }
    st0 = dem_prepare(s);
    CHECK(st0 == DEM_OK, "prepare: %s", dem_status_message(st0));
    s->w.vy[1] = (dem_real)(-eps * H / (move * dt));
    for (k = 0; k < move + hold; ++k) {
        int st;
        if (k == move) s->w.vy[1] = 0;
        if ((st = dem_step(s, dt)) != DEM_OK) { CHECK(0, "step %d: %s", k, dem_status_message(st)); break; }
    }
    for (i = 0; i < n; ++i) {
        ux[i] = s->p.x[i] - x0[i]; uy[i] = s->p.y[i] - y0[i];
        sel[i] = x0[i] > 0.25 * 2 * cols && x0[i] < 0.75 * 2 * cols && y0[i] > 0.25 * H && y0[i] < 0.75 * H;
    }
    fit_gradient(x0, y0, ux, sel, n, &exx, &d1);
    fit_gradient(x0, y0, uy, sel, n, &d2, &eyy);
    for (k = 0; k < s->b.n; ++k) {
        dem_bond_state b;
        int a = w.bi[k], c = w.bj[k];
        double fjx, fjy, dx, dy, half = 0.5 * (sel[a] + sel[c]);
        if (half == 0) continue;
        dem_bond_state_of(s, k, &b);
        /* force on j: -fn n + fs t; each interior disk takes half of each of its bonds */
        fjx = -b.fn * b.nx - b.fs * b.ny; fjy = -b.fn * b.ny + b.fs * b.nx;
        dx = b.d * b.nx; dy = b.d * b.ny;
        sxx -= half * fjx * dx; syy -= half * fjy * dy;
    }
    for (i = 0; i < n; ++i) nbi += sel[i];
    acell = dem_hex_cell_area(1) * (1 + exx) * (1 + eyy);
    sxx /= nbi * acell; syy /= nbi * acell;
    *E = syy / eyy;
    *nu = -exx / eyy;
    *sxx_rel = fabs(sxx / syy);
    *E_wall = (-s->w.fy[1] / (2.0 * cols)) / ((s->w.py[1] - top) / H);
    *f_balance = fabs(s->w.fy[0] + s->w.fy[1]) / fabs(s->w.fy[1]);
    (void)d1; (void)d2;
    free(x0); free(y0); free(ux); free(uy); free(sel);
    world_free(&w);
}

static void test_elastic_lattice(void) {
    double E, nu, sxx, Ew, fb, kn = 1, ks, Eth, nuth;
    /* central springs only: E = 2 k / sqrt(3), nu = 1/3 */
    elastic_run(kn, 0, 0, &E, &nu, &sxx, &Ew, &fb);
    Eth = 2 * kn / sqrt(3.0);
    printf("  central: E = %.6f (theory %.6f, %.2e rel), nu = %.6f (theory 1/3, %.2e rel), "
           "|sxx/syy| = %.1e, E from wall force = %.4f, wall force balance %.1e\n",
           E, Eth, fabs(E / Eth - 1), nu, fabs(3 * nu - 1), sxx, Ew, fb);
    CHECK_REL(E, Eth, 0.01, "E central springs");
    CHECK_REL(nu, 1.0 / 3, 0.01, "nu central springs");
    CHECK(sxx < 0.01, "uniaxial: |sxx/syy| = %g", sxx);
    CHECK(fb < 1e-3, "the two walls carry equal and opposite forces: %g", fb);
    CHECK_REL(Ew, Eth, 0.05, "E from the wall force (edges included)");
    /* normal + shear springs (and a bending spring, idle under uniform strain):
       E = 2 sqrt(3) kn (kn + ks) / (3 kn + ks), nu = (kn - ks) / (3 kn + ks) */
    ks = 0.5;
    elastic_run(kn, ks, 0.1, &E, &nu, &sxx, &Ew, &fb);
    Eth = 2 * sqrt(3.0) * kn * (kn + ks) / (3 * kn + ks);
    nuth = (kn - ks) / (3 * kn + ks);
    printf("  ks = kn/2: E = %.6f (theory %.6f, %.2e rel), nu = %.6f (theory %.6f, %.2e rel)\n",
           E, Eth, fabs(E / Eth - 1), nu, nuth, fabs(nu / nuth - 1));
    CHECK_REL(E, Eth, 0.01, "E normal + shear springs");
    CHECK_REL(nu, nuth, 0.01, "nu normal + shear springs");
}


static void random_disks(world *w, gsl_rng *rng, int n, double box, double rmin, double rmax);

/* ---- conservation without damping ------------------------------------------------ */

static void test_conservation(void) {
    world w;
    dem_system *s = &w.s;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    int i, k, steps = 100000, win = 10000, st = DEM_OK;
    double dt, e0, m_first = 0, m_last = 0, emax = 0, dp = 0, dl = 0, p0x, p0y, l0;
    dem_stats en;
    hex_world(&w, 8, 8, 0, 4 * 60);
    s->prm.bond_kn = 1; s->prm.bond_ks = 0.5; s->prm.bond_kb = 0.05;
    s->prm.contact_kn = 1; s->prm.skin = 0.2;
    gsl_rng_set(rng, 7);
    for (i = 0; i < w.np; ++i) { /* a random, small disturbance: velocities and spins */
        s->p.vx[i] = (dem_real)(0.01 * (gsl_rng_uniform(rng) - 0.5));
        s->p.vy[i] = (dem_real)(0.01 * (gsl_rng_uniform(rng) - 0.5));
        s->p.omega[i] = (dem_real)(0.01 * (gsl_rng_uniform(rng) - 0.5));
    }
    dt = 0.1 * crit_dt(s);
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    en = world_stats(&w);
    e0 = en.total; p0x = en.px; p0y = en.py; l0 = en.lz;
    for (k = 0; k < steps && st == DEM_OK; ++k) {
        st = dem_step(s, dt);
        en = world_stats(&w);
        if (k < win) m_first += en.total / win;
        if (k >= steps - win) m_last += en.total / win;
        if (fabs(en.total - e0) > emax) emax = fabs(en.total - e0);
        if (fabs(en.px - p0x) + fabs(en.py - p0y) > dp) dp = fabs(en.px - p0x) + fabs(en.py - p0y);
        if (fabs(en.lz - l0) > dl) dl = fabs(en.lz - l0);
    }
    CHECK(st == DEM_OK, "steps: %s", dem_status_message(st));
    printf("  %d steps at dt = 0.1 dt_crit: drift (mean of the last %d - first %d) / E = %.2e, "
           "largest |E - E0| / E = %.2e, |dP| = %.1e (P ~ %.1e), |dL| = %.1e (L ~ %.1e)\n",
           steps, win, win, fabs(m_last - m_first) / e0, emax / e0, dp, fabs(p0x) + fabs(p0y), dl, fabs(l0));
    CHECK(fabs(m_last - m_first) / e0 < 1e-6, "energy drift %g", fabs(m_last - m_first) / e0);
    CHECK(emax / e0 < 1e-2, "energy fluctuation %g", emax / e0);
    CHECK(dp < 1e-13, "linear momentum change %g", dp);
    CHECK(dl < 1e-11, "angular momentum change %g", dl);
    world_free(&w);
    /* colliding frictional disks (dashpots, Coulomb slip, no walls, no damping
       of free motion): linear momentum is still conserved (Newton's third law) */
    world_alloc(&w, 200, 0, 0, 4000);
    random_disks(&w, rng, 200, 40, 0.5, 1.5);
    s->prm.contact_kn = 100; s->prm.contact_kt = 50; s->prm.restitution = 0.5; s->prm.friction = 0.4;
    s->prm.skin = 0.2;
    for (i = 0; i < w.np; ++i) {
        s->p.vx[i] = (dem_real)(gsl_rng_uniform(rng) - 0.3);
        s->p.vy[i] = (dem_real)(gsl_rng_uniform(rng) - 0.5);
        s->p.omega[i] = (dem_real)(gsl_rng_uniform(rng) - 0.5);
    }
    dem_prepare(s);
    en = world_stats(&w);
    p0x = en.px; p0y = en.py; e0 = en.total;
    for (k = 0, st = DEM_OK, dp = 0; k < 3000 && st == DEM_OK; ++k) {
        st = dem_step(s, 0.005);
        en = world_stats(&w);
        if (fabs(en.px - p0x) + fabs(en.py - p0y) > dp) dp = fabs(en.px - p0x) + fabs(en.py - p0y);
    }
    printf("  colliding gas: |dP| = %.1e (P ~ %.1e), energy dissipated %.1f%%\n", dp, fabs(p0x) + fabs(p0y),
           100 * (1 - en.total / e0));
    CHECK(st == DEM_OK, "gas steps: %s", dem_status_message(st));
    CHECK(dp < 1e-11, "linear momentum with contacts: %g", dp);
    CHECK(en.total < e0, "dashpots and friction dissipate");
    world_free(&w);
    gsl_rng_free(rng);
}

/* ---- a single bond breaks at its strength, not before ----------------------------- */

/* Disk 0 held at the origin, disk 1 (both r = 1) moved at speed v along
   (cx, cy) from (2, 0); both DEM_FIXED (no rotation). Returns the step at
   which the bond broke (-1: never) and the displacement there. */
static int pull_bond_f(double cx, double cy, double sig_t, double tau_s, double lambda, double v, double dt,
                       int steps, double *u_at, double factor) {
    world w;
    dem_system *s = &w.s;
    dem_real f = (dem_real)factor;
    int k, broke = -1, st;
    world_alloc(&w, 2, 1, 0, 8);
    set_disk(&w, 0, 0, 0, 1, 1);
    set_disk(&w, 1, 2, 0, 1, 1);
    w.flag[0] = w.flag[1] = DEM_FIXED;
    w.bi[0] = 0; w.bj[0] = 1;
    dem_bonds_init(s);
    s->prm.bond_kn = 2; s->prm.bond_ks = 3; s->prm.bond_kb = 0.5; s->prm.bond_lambda = lambda;
    s->prm.bond_tensile_strength = sig_t; s->prm.bond_shear_strength = tau_s;
    if (factor != 1) s->b.strength = &f; /* the per-bond factor */
    s->p.vx[1] = (dem_real)(v * cx); s->p.vy[1] = (dem_real)(v * cy);
    dem_prepare(s);
    for (k = 0; k < steps; ++k) {
        st = dem_step(s, dt);
        if (s->n_broken) {
            broke = k;
            *u_at = (k + 1) * v * dt;
            CHECK(st == DEM_OK && s->n_broken == 1 && s->b.broken[0] == 1, "broken state");
            break;
        }
    }
    if (broke >= 0) { /* stays broken, and pushing back together makes a contact instead */
        s->p.vx[1] = (dem_real)(-v * cx); s->p.vy[1] = (dem_real)(-v * cy);
        for (k = 0; k < 2 * broke + 50; ++k) dem_step(s, dt);
        CHECK(s->b.broken[0] == 1 && s->n_broken_total == 1, "a broken bond stays broken");
    }
    world_free(&w);
    return broke;
}

static int pull_bond(double cx, double cy, double sig_t, double tau_s, double lambda, double v, double dt,
                     int steps, double *u_at) {
    return pull_bond_f(cx, cy, sig_t, tau_s, lambda, v, dt, steps, u_at, 1.0);
}

static void test_bond_strength(void) {
    double u = 0, v = 1e-3, dt = 0.01, du = v * dt, ut, lo, hi, Rb = 0.5, A = 2 * Rb;
    int k;
    /* tension: sigma = kn (d - d0) / A, A = 2 R_b, R_b = lambda min(r) = 0.5:
       breaks at the stretch sig_t A / kn = 0.01 * 1 / 2 */
    k = pull_bond(1, 0, 0.01, HUGE_VAL, 0.5, v, dt, 100000, &u);
    ut = 0.01 * A / 2;
    printf("  tension: broke at stretch %.6f, theory %.6f (step %.0e)\n", u, ut, du);
    CHECK(k >= 0 && u >= ut - 1e-12 && u < ut + du, "tensile break at %g, expected [%g, %g)", u, ut, ut + du);
    /* shear: disk 1 moved sideways by u with no rotation: the bond turns by
       phi = atan(u / 2), each disk by -phi relative to it, s = -(r_i + r_j) phi,
       F_s = ks |s| (r_i + r_j) / d, tau = F_s / A; the root of tau(u) = tau_s by bisection */
    k = pull_bond(0, 1, HUGE_VAL, 0.02, 0.5, v, dt, 100000, &u);
    lo = 0; hi = 1;
    while (hi - lo > 1e-14) {
        double m = 0.5 * (lo + hi), tau = 3 * 2 * atan(m / 2) * 2 / sqrt(4 + m * m) / A;
        if (tau < 0.02) lo = m; else hi = m;
    }
    printf("  shear: broke at offset %.6f, theory %.6f\n", u, hi);
    CHECK(k >= 0 && u >= hi - 1e-9 && u < hi + du + 1e-9, "shear break at %g, expected [%g, %g)", u, hi, hi + du);
    /* a per-bond strength factor of 2 doubles the tensile stretch at break */
    k = pull_bond_f(1, 0, 0.01, HUGE_VAL, 0.5, v, dt, 100000, &u, 2.0);
    printf("  tension, strength factor 2: broke at stretch %.6f, theory %.6f\n", u, 2 * ut);
    CHECK(k >= 0 && u >= 2 * ut - 1e-12 && u < 2 * ut + du, "factor-2 tensile break at %g, expected [%g, %g)", u,
          2 * ut, 2 * ut + du);
    /* compression never breaks a bond in tension mode */
    k = pull_bond(-1, 0, 0.01, HUGE_VAL, 0.5, v, dt, 500, &u);
    CHECK(k < 0, "compression did not break the bond");
}

/* ---- Coulomb sliding on a wall ------------------------------------------------------ */

/* A rigid block (two bonded disks side by side) on a floor, gravity tilted by
   beta: it sticks when tan beta < mu and otherwise slides with
   a = g (sin beta - mu cos beta). Returns the measured acceleration and the
   distance slid over the tilted phase. */
static void slide(double tanb, double mu, int churn, double *acc, double *dist) {
    world w;
    dem_system *s = &w.s;
    double g = 1, beta = atan(tanb), dt, v1 = 0, x1 = 0, t1 = 0;
    int k, settle = 4000, tilt = 6000, rebuilds;
    world_alloc(&w, 3, 1, 1, 8);
    set_disk(&w, 0, 0, 1, 1, 1);
    set_disk(&w, 1, 2, 1, 1, 1);
    /* a far disk, held or (churn) driven fast: it forces Verlet rebuilds, which
       must carry the block's tangential springs */
    set_disk(&w, 2, -100, 50, 1, 1);
    w.flag[2] = DEM_FIXED;
    w.bi[0] = 0; w.bj[0] = 1;
    dem_bonds_init(s);
    set_wall(&w, 0, 0, 0, 0, 1);
    s->prm.bond_kn = 1e4; s->prm.bond_ks = 1e4; s->prm.bond_kb = 1e4;
    s->prm.contact_kn = 1e4; s->prm.contact_kt = 1e4; s->prm.restitution = 0.2;
    s->prm.wall_friction = mu;
    s->prm.gravity_y = -g;
    dt = 0.1 * crit_dt(s);
    dem_prepare(s);
    for (k = 0; k < settle; ++k) dem_step(s, dt);
    s->prm.gravity_x = g * sin(beta); s->prm.gravity_y = -g * cos(beta);
    if (churn) s->p.vx[2] = (dem_real)(0.2 * s->prm.skin / dt);
    rebuilds = s->rebuilds;
    for (k = 0; k < tilt; ++k) {
        dem_step(s, dt);
        if (k == tilt / 3) { v1 = 0.5 * (s->p.vx[0] + s->p.vx[1]); t1 = s->t; x1 = s->p.x[0]; }
    }
    *acc = (0.5 * (s->p.vx[0] + s->p.vx[1]) - v1) / (s->t - t1);
    *dist = s->p.x[0] - x1;
    CHECK(fabs(s->w.fy[0] + 2 * g * cos(beta)) < 1e-3 * 2 * g, "wall carries the weight: %g", (double)s->w.fy[0]);
    if (churn) CHECK(s->rebuilds - rebuilds > 1000, "rebuilds while stuck: %d", s->rebuilds - rebuilds);
    world_free(&w);
}

static void test_coulomb_slide(void) {
    double mu = 0.5, a, d, tb = 0.6, th;
    slide(0.45, mu, 0, &a, &d);
    printf("  tan beta = 0.45 < mu: moved %.2e, acceleration %.2e\n", d, a);
    /* stuck: only the tangential springs' elastic give, mu m g / kt ~ 1e-4 */
    CHECK(fabs(d) < 1e-4 && fabs(a) < 1e-5, "sticks below the Coulomb limit: moved %g, a %g", d, a);
    slide(0.45, mu, 1, &a, &d);
    printf("  the same with a Verlet rebuild every few steps: moved %.2e\n", d);
    CHECK(fabs(d) < 1e-4 && fabs(a) < 1e-5, "tangential history survives rebuilds: moved %g, a %g", d, a);
    slide(tb, mu, 0, &a, &d);
    th = (sin(atan(tb)) - mu * cos(atan(tb)));
    printf("  tan beta = 0.6 > mu: acceleration %.6f, theory g (sin b - mu cos b) = %.6f\n", a, th);
    CHECK_REL(a, th, 0.01, "slides at the Coulomb limit");
}

/* ---- the Verlet list equals brute force ----------------------------------------------- */

static int list_has(const dem_system *s, int i, int j) {
    int k;
    for (k = 0; k < s->c.n; ++k)
        if (s->c.i[k] == i && s->c.j[k] == j) return 1;
    return 0;
}

static void random_disks(world *w, gsl_rng *rng, int n, double box, double rmin, double rmax) {
    int i, j, tries;
    for (i = 0; i < n; ++i) {
        double x = 0, y = 0, r = rmin + (rmax - rmin) * gsl_rng_uniform(rng);
        for (tries = 0; tries < 100000; ++tries) {
            int ok = 1;
            x = rmax + (box - 2 * rmax) * gsl_rng_uniform(rng);
            y = rmax + (box - 2 * rmax) * gsl_rng_uniform(rng);
            for (j = 0; j < i && ok; ++j) {
                double dx = x - w->s.p.x[j], dy = y - w->s.p.y[j], c = r + w->rad[j] - 0.2 * rmin;
                if (dx * dx + dy * dy < c * c) ok = 0;
            }
            if (ok) break;
        }
        set_disk(w, i, x, y, r, r * r);
    }
}

/* Pairs in the list versus all pairs closer than r_i + r_j + skin (and disks
   within r_i + skin of a wall); bad counts the mismatches either way. */
static int compare_brute(const dem_system *s, double skin, int *listed) {
    int i, j, k, bad = 0, want = 0;
    const dem_particles *p = &s->p;
    for (i = 0; i < p->n; ++i) {
        for (j = i + 1; j < p->n; ++j) {
            double dx = p->x[j] - p->x[i], dy = p->y[j] - p->y[i], c = p->radius[i] + p->radius[j] + skin;
            if (dx * dx + dy * dy < c * c) { ++want; bad += !list_has(s, i, j); }
        }
        for (k = 0; k < s->w.n; ++k) {
            double g = (p->x[i] - s->w.px[k]) * s->w.nx[k] + (p->y[i] - s->w.py[k]) * s->w.ny[k];
            if (g < p->radius[i] + skin) { ++want; bad += !list_has(s, i, -1 - k); }
        }
    }
    *listed = s->c.n;
    return bad + abs(s->c.n - want);
}

static void test_grid_brute_force(void) {
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    int trial, bad_total = 0, miss_total = 0, listed = 0, rebuilds = 0, touching = 0;
    gsl_rng_set(rng, 11);
    for (trial = 0; trial < 6; ++trial) {
        world w;
        dem_system *s = &w.s;
        int n = 300 + 100 * trial, i, k, bad, st;
        /* dense boxes, and a sparse spread (trial 5: the grid must coarsen) */
        double box = trial == 5 ? 2000.0 : sqrt(n * 3.0) * 2.0, skin = 0.1 + 0.1 * trial;
        world_alloc(&w, n, 0, 4, 20 * n);
        random_disks(&w, rng, n, box, 0.5, 1.5);
        set_wall(&w, 0, 0, 0, 0, 1); set_wall(&w, 1, 0, box, 0, -1);
        set_wall(&w, 2, 0, 0, 1, 0); set_wall(&w, 3, box, 0, -1, 0);
        s->prm.skin = skin; s->prm.contact_kn = 100; s->prm.contact_kt = 50; s->prm.restitution = 0.5;
        st = dem_prepare(s);
        CHECK(st == DEM_OK, "prepare: %s", dem_status_message(st));
        bad = compare_brute(s, skin, &listed);
        bad_total += bad;
        /* moving: every touching pair is listed at every step */
        for (i = 0; i < n; ++i) {
            s->p.vx[i] = (dem_real)(gsl_rng_uniform(rng) - 0.5);
            s->p.vy[i] = (dem_real)(gsl_rng_uniform(rng) - 0.5);
        }
        for (k = 0; k < 300 && trial < 5; ++k) {
            int a, b, before = s->rebuilds;
            st = dem_step(s, 0.01);
            if (st) { CHECK(0, "step %s", dem_status_message(st)); break; }
            if (s->rebuilds != before) ++rebuilds;
            for (a = 0; a < n; ++a)
                for (b = a + 1; b < n; ++b) {
                    double dx = s->p.x[b] - s->p.x[a], dy = s->p.y[b] - s->p.y[a], c = s->p.radius[a] + s->p.radius[b];
                    if (dx * dx + dy * dy < c * c) { ++touching; miss_total += !list_has(s, a, b); }
                }
        }
        world_free(&w);
    }
    printf("  6 random packings (300..800 disks, last one sparse): %d mismatches; "
           "%d rebuilds while moving, %d of %d touching pairs missed\n", bad_total, rebuilds, miss_total, touching);
    CHECK(bad_total == 0, "list equals brute force (%d mismatches)", bad_total);
    CHECK(miss_total == 0, "touching pairs always listed (%d missed)", miss_total);
    CHECK(rebuilds > 0, "the list was rebuilt while moving");
    CHECK(touching > 1000, "disks collided (%d touching pairs seen)", touching);
    gsl_rng_free(rng);
}

/* ---- a force-driven wall (a piston) --------------------------------------------------- */

static void test_force_wall(void) {
    world w;
    dem_system *s = &w.s;
    double F = 2, kn = 100, dt, ov;
    int k;
    world_alloc(&w, 1, 0, 2, 8);
    set_disk(&w, 0, 0, 1, 1, 1);
    set_wall(&w, 0, 0, 0, 0, 1);
    set_wall(&w, 1, 0, 2, 0, -1);
    w.wmode[1] = DEM_WALL_FORCE; w.wmass[1] = 3; w.wfy[1] = (dem_real)(-F);
    s->prm.contact_kn = kn; s->prm.restitution = 0.3;
    dt = 0.1 * crit_dt(s);
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    for (k = 0; k < 20000; ++k) if (dem_step(s, dt)) break;
    ov = F / kn;
    printf("  piston: floor force %.9f (theory %.1f), piston at %.9f (theory %.9f)\n", (double)s->w.fy[0], -F,
           (double)s->w.py[1], 2 - 2 * ov);
    CHECK_NEAR(s->w.fy[0], -F, 1e-6, "floor carries the piston's force");
    CHECK_NEAR(s->w.fy[1], F, 1e-6, "piston carries its force");
    CHECK_NEAR(s->w.py[1], 2 - 2 * ov, 1e-8, "piston rests at two overlaps F/kn");
    world_free(&w);
}

/* ---- capacity ---------------------------------------------------------------------- */

static void test_capacity(void) {
    world w;
    dem_system *s = &w.s;
    int st, k, n, broken[1];
    dem_real x5;
    /* contact list too small at prepare: status, list untouched */
    hex_world(&w, 4, 4, 0, 5);
    st = dem_prepare(s);
    CHECK(st == DEM_ERR_CAPACITY, "prepare with a small contact list: %s", dem_status_message(st));
    CHECK(s->c.n == 0 && !s->prep.done, "nothing listed, not prepared");
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_NOT_PREPARED, "step before a successful prepare: %s", dem_status_message(st));
    n = w.np;
    world_free(&w);
    /* a list that fits at prepare (empty, capacity 0), overflowing when a disk
       comes within the skin of another: the step is refused, nothing changes */
    world_alloc(&w, 2, 0, 0, 0);
    set_disk(&w, 0, 0, 0, 1, 1);
    set_disk(&w, 1, 10, 0, 1, 1);
    s->p.vx[0] = 1;
    st = dem_prepare(s);
    CHECK(st == DEM_OK && s->c.n == 0, "prepare: %s", dem_status_message(st));
    for (k = 0; k < 10000 && (st = dem_step(s, 0.01)) == DEM_OK; ++k) {}
    x5 = s->p.x[0];
    CHECK(st == DEM_ERR_CAPACITY, "contact list overflow in a step: %s", dem_status_message(st));
    CHECK(s->p.x[1] - s->p.x[0] - 2 < s->prm.skin && s->p.x[1] - s->p.x[0] - 2 > 0, "refused when the pair came within the skin");
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_CAPACITY && s->p.x[0] == x5 && s->p.vx[0] == 1 && s->c.n == 0, "a refused step changes nothing");
    world_free(&w);
    /* more bonds break in a step than broken_list holds */
    hex_world(&w, 3, 3, 0, 64);
    s->prm.bond_tensile_strength = 1e-3;
    s->broken_list = broken; s->broken_cap = 1;
    for (k = 0; k < w.np; ++k) s->p.vx[k] = (dem_real)(0.5 * k);
    dem_prepare(s); /* the forces are evaluated at rest: nothing breaks */
    CHECK(s->n_broken == 0, "nothing breaks at rest");
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_CAPACITY, "broken list overflow: %s", dem_status_message(st));
    CHECK(s->n_broken > 1 && broken[0] >= 0 && broken[0] < w.nb, "all counted (%d), first listed (%d)", s->n_broken, broken[0]);
    for (k = 0, n = 0; k < w.nb; ++k) n += s->b.broken[k];
    CHECK(n == s->n_broken, "every counted bond marked broken (%d vs %d)", n, s->n_broken);
    world_free(&w);
}

/* ---- invalid input: each failure its own status --------------------------------------- */

static void test_invalid_input(void) {
    world w;
    dem_system *s = &w.s;
    int st, a, b, bi1, bj1;
    long where;
    dem_real save;
    hex_world(&w, 3, 3, 1, 64);
    set_wall(&w, 0, 0, 0, 0, 1);
    CHECK(dem_check(s, &where) == DEM_OK, "a valid system passes");
    save = w.rad[2]; w.rad[2] = 0;
    st = dem_check(s, &where);
    CHECK(st == DEM_ERR_BAD_PARTICLE && where == 2, "zero radius: %s at %ld", dem_status_message(st), where);
    w.rad[2] = save; w.inertia[4] = -1;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARTICLE && where == 4, "negative inertia");
    w.inertia[4] = 0.5; w.flag[1] = 7;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARTICLE && where == 1, "unknown flag");
    w.flag[1] = 0; s->p.vy[3] = (dem_real)NAN;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_STATE && where == 3, "NaN velocity");
    s->p.vy[3] = 0; s->p.x[0] = (dem_real)HUGE_VAL;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_STATE && where == 0, "infinite position");
    CHECK(dem_prepare(s) == DEM_ERR_BAD_STATE, "prepare refuses a non-finite position");
    s->p.x[0] = 1; bi1 = w.bi[1]; bj1 = w.bj[1]; w.bj[1] = w.bi[1];
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_BOND && where == 1, "self bond");
    w.bj[1] = 99;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_BOND && where == 1, "bond out of range");
    CHECK(dem_bonds_init(s) == DEM_ERR_BAD_BOND, "bonds_init refuses it too");
    w.bi[1] = bi1; w.bj[1] = bj1;
    dem_bonds_init(s);
    w.wny[0] = 2;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_WALL && where == 0, "wall normal not unit");
    w.wny[0] = 1; w.wmode[0] = DEM_WALL_FORCE; w.wmass[0] = 0;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_WALL, "force-driven wall without mass");
    w.wmode[0] = DEM_WALL_VELOCITY;
    s->prm.restitution = 0;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARAMS && where == -1, "restitution 0");
    CHECK(dem_prepare(s) == DEM_ERR_BAD_PARAMS, "prepare checks the parameters");
    s->prm.restitution = 1; s->prm.local_damping = 1;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARAMS, "local damping 1");
    s->prm.local_damping = 0; s->prm.skin = 0;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARAMS, "skin 0");
    s->prm.skin = 0.1; s->prm.contact_kn = -1;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARAMS, "negative stiffness");
    s->prm.contact_kn = 1; s->prm.bond_tensile_strength = 0;
    CHECK(dem_check(s, &where) == DEM_ERR_BAD_PARAMS, "zero strength");
    s->prm.bond_tensile_strength = HUGE_VAL;
    CHECK(dem_check(s, &where) == DEM_OK, "valid again");
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    CHECK(dem_step(s, 0) == DEM_ERR_BAD_STEP && dem_step(s, -1) == DEM_ERR_BAD_STEP &&
          dem_step(s, NAN) == DEM_ERR_BAD_STEP && dem_step(s, HUGE_VAL) == DEM_ERR_BAD_STEP, "bad time steps");
    s->p.x = NULL;
    CHECK(dem_check(s, &where) == DEM_ERR_INVALID_ARGUMENT && dem_step(s, 0.01) == DEM_ERR_INVALID_ARGUMENT &&
          dem_prepare(s) == DEM_ERR_INVALID_ARGUMENT, "null array");
    CHECK(dem_check(NULL, &where) == DEM_ERR_INVALID_ARGUMENT, "null system");
    world_free(&w);
    /* every status has its own name and text */
    for (a = DEM_ERR_UNSTABLE; a <= 0; ++a) {
        CHECK(strcmp(dem_status_message(a), "unknown dem status") != 0, "status %d named", a);
        for (b = a + 1; b <= 0; ++b)
            CHECK(strcmp(dem_status_message(a), dem_status_message(b)) != 0, "statuses %d %d differ", a, b);
    }
    CHECK(strcmp(dem_status_message(-99), "unknown dem status") == 0, "unknown status");
}

/* ---- a blow-up is a status, never a silent NaN -------------------------------------------- */

static void test_blow_up(void) {
    double factors[6] = {5, 50, 1e6, 5, 50, 1e6};
    int f;
    for (f = 0; f < 6; ++f) {
        world w;
        dem_system *s = &w.s;
        int k, st = DEM_OK, silent_nan = 0, i;
        double dt;
        hex_world(&w, 6, 6, 0, 2000);
        /* a thin skin stops the step before moving; a huge one lets it run to the overlap check */
        s->prm.skin = f < 3 ? 0.5 : 1e3;
        s->prm.allow_large_dt = 1; /* the blow-up checks, not the dt limit, are under test */
        for (i = 0; i < w.np; ++i) s->p.vx[i] = (dem_real)(1e-3 * ((i * 7) % 5 - 2));
        dt = factors[f] * crit_dt(s);
        dem_prepare(s);
        for (k = 0; k < 100000 && st == DEM_OK; ++k) {
            st = dem_step(s, dt);
            for (i = 0; st == DEM_OK && i < w.np; ++i)
                if (!(s->p.x[i] == s->p.x[i]) || !(s->p.vx[i] == s->p.vx[i])) silent_nan = 1;
        }
        printf("  dt = %g dt_crit, skin %g: %.40s after %d steps\n", factors[f], s->prm.skin, dem_status_message(st), k);
        CHECK(st == DEM_ERR_BLOW_UP || st == DEM_ERR_NON_FINITE, "reported: %s", dem_status_message(st));
        CHECK(!silent_nan, "no NaN under an OK status");
        world_free(&w);
    }
}

/* ---- random dense packing ----------------------------------------------------------- */

static int pack(int n, unsigned long long seed, dem_real *x, dem_real *y, dem_real *r, double box[4]) {
    dem_pack_spec sp = dem_default_pack_spec();
    size_t bytes = dem_pack_work_bytes(n);
    void *work = malloc(bytes);
    int st;
    sp.n = n; sp.r_min = 0.5; sp.r_max = 1.0; sp.aspect = 1.0; sp.seed = seed;
    st = dem_random_pack(&sp, x, y, r, work, bytes, box);
    free(work);
    return st;
}

static void test_random_pack(void) {
    enum { N = 300 };
    static dem_real x[N], y[N], r[N], x2[N], y2[N], r2[N], x3[N], y3[N], r3[N];
    double box[4], box2[4], box3[4], area = 0, phi, maxov = 0, rmean = 0, out = 0;
    int st, i, j, same = 1, differ = 0, z = 0, rattlers = 0;
    st = pack(N, 42, x, y, r, box);
    CHECK(st == DEM_OK, "pack: %s", dem_status_message(st));
    st = pack(N, 42, x2, y2, r2, box2);
    st |= pack(40, 43, x3, y3, r3, box3);
    for (i = 0; i < N; ++i) same &= x[i] == x2[i] && y[i] == y2[i] && r[i] == r2[i];
    for (i = 0; i < 40; ++i) differ |= x[i] != x3[i];
    CHECK(st == DEM_OK && same && box[2] == box2[2], "deterministic for a seed");
    CHECK(differ, "another seed, another packing");
    for (i = 0; i < N; ++i) {
        int zi = 0;
        area += PI * r[i] * r[i];
        rmean += r[i] / N;
        if (x[i] - r[i] < box[0] - 0.01 || x[i] + r[i] > box[2] + 0.01 || y[i] - r[i] < box[1] - 0.01 ||
            y[i] + r[i] > box[3] + 0.01) out += 1;
        for (j = 0; j < N; ++j) {
            double dx = x[j] - x[i], dy = y[j] - y[i], ov = r[i] + r[j] - sqrt(dx * dx + dy * dy);
            if (j == i) continue;
            if (ov > maxov) maxov = ov;
            if (ov > -1e-3) ++zi;
        }
        zi += (x[i] - r[i] < box[0] + 1e-3) + (x[i] + r[i] > box[2] - 1e-3) + (y[i] - r[i] < box[1] + 1e-3) +
              (y[i] + r[i] > box[3] - 1e-3);
        if (zi < 2) ++rattlers; else z += zi;
    }
    phi = area / ((box[2] - box[0]) * (box[3] - box[1]));
    printf("  %d disks, r in [0.5, 1]: area fraction %.4f, largest overlap %.2e, mean contacts %.2f "
           "(%d rattlers), mean radius %.4f\n", N, phi, maxov, (double)z / (N - rattlers), rattlers, rmean);
    /* frictionless polydisperse disks jam near phi = 0.84 (O'Hern et al. 2003) */
    CHECK(phi > 0.80 && phi < 0.88, "dense: area fraction %g", phi);
    CHECK(maxov < 0.02 * 0.5, "overlaps small: %g", maxov);
    CHECK(out == 0, "inside the box");
    /* isostatic frictionless disks: about 4 contacts each (walls counted), rattlers aside */
    CHECK((double)z / (N - rattlers) > 3.6, "mean contact number %g", (double)z / (N - rattlers));
    CHECK_NEAR(rmean, 0.75, 4 * 0.5 / sqrt(12.0 * N), "radii uniform in [0.5, 1]");
}

/* A few disks of one size, the stiffest packings: the wall servo met its target
   within a step and chattered (the walls reversing every step, the pressure
   never within 5%) until the step limit, DEM_ERR_BLOW_UP for one disk and for
   4 or 20 of radius 1. One disk ends touching all four walls: the box is
   2 r less an overlap of about 1e-3 r at each wall. */
static void test_random_pack_few(void) {
    static const struct { int n; double r_min, r_max; unsigned long long seed; } cases[] = {
        {1, 1, 1, 0}, {1, 0.5, 1, 1}, {4, 1, 1, 0}, {20, 1, 1, 1}, {2, 1, 1, 3}, {7, 1, 1, 1}};
    int c;
    for (c = 0; c < (int)(sizeof cases / sizeof cases[0]); ++c) {
        enum { NMAX = 20 };
        dem_real x[NMAX], y[NMAX], r[NMAX];
        double box[4] = {0, 0, 0, 0}, maxov = 0;
        dem_pack_spec sp = dem_default_pack_spec();
        int n = cases[c].n, st, i, j, out = 0;
        size_t bytes = dem_pack_work_bytes(n);
        void *work = malloc(bytes);
        sp.n = n; sp.r_min = cases[c].r_min; sp.r_max = cases[c].r_max; sp.seed = cases[c].seed;
        st = dem_random_pack(&sp, x, y, r, work, bytes, box);
        free(work);
        CHECK(st == DEM_OK, "n = %d, r in [%g, %g], seed %llu: %s", n, sp.r_min, sp.r_max, sp.seed,
              dem_status_message(st));
        if (st != DEM_OK) continue;
        for (i = 0; i < n; ++i) {
            out += x[i] - r[i] < box[0] - 0.01 * r[i] || x[i] + r[i] > box[2] + 0.01 * r[i] ||
                   y[i] - r[i] < box[1] - 0.01 * r[i] || y[i] + r[i] > box[3] + 0.01 * r[i];
            for (j = 0; j < i; ++j) {
                double dx = x[j] - x[i], dy = y[j] - y[i], ov = r[i] + r[j] - sqrt(dx * dx + dy * dy);
                if (ov > maxov) maxov = ov;
            }
        }
        CHECK(out == 0 && maxov < 0.02 * sp.r_min, "n = %d: inside the box, overlaps %.2e", n, maxov);
        if (n == 1)
            CHECK(fabs(box[2] - box[0] - 2 * r[0]) < 1e-2 * r[0] && fabs(box[3] - box[1] - 2 * r[0]) < 1e-2 * r[0],
                  "one disk of radius %g: box %.6g x %.6g", (double)r[0], box[2] - box[0], box[3] - box[1]);
    }
}

/* ---- external forces ------------------------------------------------------------ */

/* A free disk under a constant external force and torque (no contacts):
   velocity Verlet is exact for a constant force, v = F t / m, x = F t^2 / (2m). */
static void test_external_force(void) {
    world w;
    dem_system *s = &w.s;
    dem_real fx = 0.3, fy = -0.2, tq = 0.05;
    double dt = 1e-3, t;
    int k;
    world_alloc(&w, 1, 0, 0, 8);
    set_disk(&w, 0, 0, 0, 1, 2);
    s->p.fx_ext = &fx; s->p.fy_ext = &fy; s->p.torque_ext = &tq;
    dem_prepare(s);
    for (k = 0; k < 1000; ++k) dem_step(s, dt);
    t = 1000 * dt;
    CHECK_REL(s->p.vx[0], fx * t / 2, 1e-12, "vx = F t / m");
    CHECK_REL(s->p.y[0], fy * t * t / 4, 1e-10, "y = F t^2 / (2 m)");
    CHECK_REL(s->p.omega[0], tq * t / s->p.inertia[0], 1e-12, "omega = T t / I");
    printf("  constant external force: vx %.12f (exact %.12f), y %.12f (exact %.12f)\n", (double)s->p.vx[0],
           fx * t / 2, (double)s->p.y[0], fy * t * t / 4);
    fx = NAN;
    CHECK(dem_check(s, NULL) == DEM_ERR_BAD_STATE, "a NaN external force is caught by dem_check");
    world_free(&w);
}

/* ---- switching a feature off: the lean path gives what the full path gives ---- */

/* A bonded 6 x 6 lattice squeezed by two walls, with spins, stepped 3000
   times; out: positions (and theta) at the end. */
static void squeeze_run(double ks, double kb, double mu, double strength, int rotation, double *xy,
                        double *theta_change, double *max_torque) {
    world w;
    dem_system *s = &w.s;
    int i, k;
    double dt;
    hex_world(&w, 6, 6, 2, 600);
    set_wall(&w, 0, 0, 0, 0, 1); set_wall(&w, 1, 0, 1 + 5 * sqrt(3.0) + 1, 0, -1);
    s->w.vy[0] = 0.002; s->w.vy[1] = -0.002;
    s->prm.bond_kn = 1; s->prm.bond_ks = ks; s->prm.bond_kb = kb; s->prm.contact_kn = 1;
    s->prm.contact_kt = 0.5; s->prm.friction = mu; s->prm.wall_friction = mu; s->prm.restitution = 0.7;
    s->prm.bond_tensile_strength = strength; s->prm.bond_shear_strength = strength;
    s->prm.rotation = rotation; s->prm.skin = 0.2;
    for (i = 0; i < w.np; ++i) { s->p.omega[i] = (dem_real)(0.01 * ((i * 7) % 5 - 2)); s->p.vx[i] = (dem_real)(0.001 * (i % 3 - 1)); }
    dem_bonds_init(s);
    dt = 0.1 * crit_dt(s);
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    *theta_change = 0; *max_torque = 0;
    for (k = 0; k < 3000; ++k) {
        int st = dem_step(s, dt);
        if (st != DEM_OK) { CHECK(st == DEM_OK, "step %d: %s", k, dem_status_message(st)); break; }
        for (i = 0; i < w.np; ++i) if (fabs(s->p.torque[i]) > *max_torque) *max_torque = fabs(s->p.torque[i]);
    }
    for (i = 0; i < w.np; ++i) {
        xy[2 * i] = s->p.x[i]; xy[2 * i + 1] = s->p.y[i];
        if (fabs(s->p.theta[i]) > *theta_change) *theta_change = fabs(s->p.theta[i]);
    }
    world_free(&w);
}

static double max_diff(const double *a, const double *b, int n) {
    double d = 0;
    int i;
    for (i = 0; i < n; ++i) if (fabs(a[i] - b[i]) > d) d = fabs(a[i] - b[i]);
    return d;
}

static void test_feature_switches(void) {
    enum { N = 2 * 33 };
    double a[N], b[N], th, tq, th2, tq2, d;
    world w;
    /* central bonds (ks = kb = 0) skip the angles: same as a 1e-300 shear spring */
    squeeze_run(0, 0, 0.5, HUGE_VAL, 1, a, &th, &tq);
    squeeze_run(1e-300, 1e-300, 0.5, HUGE_VAL, 1, b, &th2, &tq2);
    d = max_diff(a, b, N);
    printf("  central bonds, lean path vs angles with ks = kb = 1e-300: positions differ by %.1e\n", d);
    CHECK(d <= 1e-14, "central bonds: %g", d);
    /* friction 0 skips the tangential springs: same as mu = 1e-300 */
    squeeze_run(0.5, 0.05, 0, HUGE_VAL, 1, a, &th, &tq);
    squeeze_run(0.5, 0.05, 1e-300, HUGE_VAL, 1, b, &th2, &tq2);
    d = max_diff(a, b, N);
    printf("  friction off vs mu = 1e-300: positions differ by %.1e\n", d);
    CHECK(d <= 1e-14, "friction off: %g", d);
    /* infinite strengths skip the breaking test: same as strengths 1e300 */
    squeeze_run(0.5, 0.05, 0.5, HUGE_VAL, 1, a, &th, &tq);
    squeeze_run(0.5, 0.05, 0.5, 1e300, 1, b, &th2, &tq2);
    d = max_diff(a, b, N);
    CHECK(d == 0, "breaking off: %g", d);
    /* rotation off: theta stays 0, no torque is summed; with rotation the same
       run turns the disks */
    squeeze_run(0.5, 0.05, 0.5, HUGE_VAL, 0, a, &th, &tq);
    squeeze_run(0.5, 0.05, 0.5, HUGE_VAL, 1, b, &th2, &tq2);
    printf("  rotation off: largest |theta| %.1e, |torque| %.1e (on: %.1e, %.1e)\n", th, tq, th2, tq2);
    CHECK(th == 0 && tq == 0, "rotation off: theta %g, torque %g", th, tq);
    CHECK(th2 > 1e-4 && tq2 > 0, "rotation on turns the disks: %g", th2);
    world_alloc(&w, 1, 0, 0, 4);
    set_disk(&w, 0, 0, 0, 1, 1);
    w.s.prm.rotation = 2;
    CHECK(dem_prepare(&w.s) == DEM_ERR_BAD_PARAMS, "rotation = 2 is refused");
    world_free(&w);
}

/* The stepping path tracks each bond's angle without atan2: a bonded pair
   that spins through several turns (slow: the series; fast: more than 0.01
   rad a step, the atan2 fallback) ends with the same bond forces as the
   exact read-back (dem_bond_state_of, atan2 of the present positions). */
static void test_tracked_bond_angle(void) {
    static const double spins[2] = {0.1, 0.5};
    int m;
    for (m = 0; m < 2; ++m) {
        world w;
        dem_system *s = &w.s;
        dem_bond_state b;
        double dt, turns, fx, fy, err, scale;
        int k, st = DEM_OK;
        world_alloc(&w, 2, 1, 0, 8);
        set_disk(&w, 0, -1, 0, 1, 1); set_disk(&w, 1, 1, 0, 1, 1);
        w.bi[0] = 0; w.bj[0] = 1;
        s->prm.bond_kn = 1; s->prm.bond_ks = 0.5; s->prm.bond_kb = 0.1; s->prm.skin = 0.5;
        dem_bonds_init(s);
        /* rigid spin of the pair about its centre, plus a twist and a stretch */
        s->p.vy[0] = (dem_real)-spins[m]; s->p.vy[1] = (dem_real)spins[m];
        s->p.omega[0] = (dem_real)(spins[m] + 0.01); s->p.omega[1] = (dem_real)(spins[m] - 0.02);
        s->p.vx[1] = 0.01;
        dt = 0.05 * crit_dt(s);
        CHECK(dem_prepare(s) == DEM_OK, "prepare");
        for (k = 0; k < 20000 && st == DEM_OK; ++k) st = dem_step(s, dt);
        CHECK(st == DEM_OK, "spin %g: %s", spins[m], dem_status_message(st));
        dem_bond_state_of(s, 0, &b);
        fx = -b.fn * b.nx - b.fs * b.ny; fy = -b.fn * b.ny + b.fs * b.nx;
        err = fabs(fx - s->p.fx[1]) + fabs(fy - s->p.fy[1]);
        scale = fabs(b.fn) + fabs(b.fs);
        turns = fabs(s->p.theta[1]) / (2 * 3.14159265358979323846);
        printf("  spin %g rad/s, %.1f turns, %.3g rad a step: tracked vs atan2 bond force differ by %.1e of %.1e\n",
               spins[m], turns, spins[m] * dt, err, scale);
        CHECK(turns > 1, "the pair turned %g times", turns);
        CHECK(err <= 1e-9 * scale, "tracked bond force off by %g of %g", err, scale);
        world_free(&w);
    }
}

/* ---- regressions: sizes, skipped checks, far positions, duplicates, dt -------- */

/* The packer's scratch from its documented arrays, a lower bound: 9 n + 32 + cap
   reals and 3 cap ints (cap = 6 n + 64), and its system's work block: the grid
   (2n + 17 ints), the cell list and the bond and old-list indices (3 n + 2), the
   new list (3 cap ints, cap reals) and the references (2 n + 8 reals). */
static double pack_bytes_floor(double n) {
    double cap = 6 * n + 64, R = (double)sizeof(dem_real), I = (double)sizeof(int);
    return (9 * n + 32 + cap) * R + 3 * cap * I + (2 * n + 17 + 3 * n + 2 + 3 * cap) * I + (cap + 2 * n + 8) * R;
}

/* Size functions never truncate (dem_pack_work_reals/ints went through (int)cap
   and gave 9.2e9 ints for 16.4e9 at n = 4e8): an n the packer can take gets at
   least its documented bytes, any other n 0. A short, missing or misaligned
   block is refused before anything is written. */
static void test_work_sizes(void) {
    static const int ns[] = {1, 300, 100000, 300000000, (INT_MAX - 64) / 6, (INT_MAX - 64) / 6 + 1, 400000000,
                             INT_MAX, 0, -5};
    world w;
    dem_system *s = &w.s;
    dem_system big = dem_default_system();
    unsigned long long d0;
    size_t bytes;
    void *block;
    int k, bad = 0, st;
    for (k = 0; k < (int)(sizeof ns / sizeof ns[0]); ++k) {
        size_t b = dem_pack_work_bytes(ns[k]);
        int in_range = ns[k] >= 1 && ns[k] <= (INT_MAX - 64) / 6;
        if (in_range ? !((double)b >= pack_bytes_floor(ns[k])) : b != 0) {
            ++bad;
            printf("  dem_pack_work_bytes(%d) = %.4g, documented need %.4g%s\n", ns[k], (double)b,
                   pack_bytes_floor(ns[k]), in_range ? "" : " (n out of range: expected 0)");
        }
    }
    CHECK(bad == 0, "%d packer sizes wrong", bad);
    /* the largest system an int counts: no wrap */
    big.p.n = INT_MAX; big.b.n = INT_MAX; big.w.n = INT_MAX; big.c.cap = INT_MAX;
    bytes = dem_work_bytes(&big);
    CHECK(bytes == 0 || (double)bytes >= (2.0 * 8 + 4 * 3 + 4 * 4) * INT_MAX, "dem_work_bytes(INT_MAX counts) = %.4g",
          (double)bytes);
    big.b.n = -1;
    CHECK(dem_work_bytes(&big) == 0 && dem_work_bytes(NULL) == 0, "negative count or NULL: 0");
    /* short, missing, misaligned */
    hex_world(&w, 4, 4, 0, 200);
    bytes = s->work_bytes;
    block = s->work;
    d0 = world_digest(&w);
    s->work_bytes = bytes - 1;
    CHECK(dem_check(s, NULL) == DEM_ERR_WORK_SIZE && dem_prepare(s) == DEM_ERR_WORK_SIZE && world_digest(&w) == d0,
          "a block one byte short: DEM_ERR_WORK_SIZE, nothing written");
    s->work = NULL; s->work_bytes = bytes;
    CHECK(dem_prepare(s) == DEM_ERR_WORK_SIZE, "no block: DEM_ERR_WORK_SIZE");
    s->work = grab(&w, bytes + 8);
    s->work = (char *)s->work + 4;
    CHECK(dem_prepare(s) == DEM_ERR_INVALID_ARGUMENT && world_digest(&w) == d0, "a block at an odd address");
    s->work = block;
    CHECK(dem_prepare(s) == DEM_OK, "the right block");
    d0 = world_digest(&w);
    s->work_bytes = bytes / 2;
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_WORK_SIZE && world_digest(&w) == d0, "dem_step with a short block: %s",
          dem_status_message(st));
    world_free(&w);
    /* the packer: refused before writing */
    {
        dem_pack_spec sp = dem_default_pack_spec();
        dem_real x[4] = {-2, -2, -2, -2}, y[4], r[4];
        double box[4];
        size_t pb = dem_pack_work_bytes(4);
        void *pw = malloc(pb);
        sp.n = 4;
        st = dem_random_pack(&sp, x, y, r, pw, pb - 1, box);
        CHECK(st == DEM_ERR_WORK_SIZE && x[0] == -2, "packer, short block: %s", dem_status_message(st));
        sp.n = 400000000;
        CHECK(dem_random_pack(&sp, x, y, r, pw, pb, box) == DEM_ERR_TOO_LARGE, "packer, n = 4e8");
        sp.n = 4; sp.r_min = 1e-200; sp.r_max = 2e-200; /* the disks' area underflows: no box */
        CHECK(dem_random_pack(&sp, x, y, r, pw, pb, box) == DEM_ERR_INVALID_ARGUMENT, "packer, radii 1e-200");
        free(pw);
    }
}

/* dem_prepare and dem_step without dem_check: a bond naming no disk is a
   status, never a write out of range (it overflowed a heap buffer in
   dem_prepare); radius 0 and a zero wall normal are refused (they ran 100
   steps as DEM_OK); contact entries and counts changed by hand are refused. */
static void test_prepare_unchecked(void) {
    world w;
    dem_system *s = &w.s;
    dem_bond_state b;
    dem_stats e;
    unsigned long long d0;
    int st, k, ok_steps, save_j;
    hex_world(&w, 4, 4, 1, 200);
    set_wall(&w, 0, 0, 0, 0, 1);
    d0 = world_digest(&w);
    save_j = w.bj[3];
    w.bj[3] = 100000000;
    st = dem_prepare(s);
    CHECK(st == DEM_ERR_BAD_BOND && world_digest(&w) == d0, "bond to disk 1e8: %s", dem_status_message(st));
    w.bj[3] = -7;
    st = dem_prepare(s);
    CHECK(st == DEM_ERR_BAD_BOND && world_digest(&w) == d0, "bond to disk -7: %s", dem_status_message(st));
    CHECK(dem_bond_state_of(s, 3, &b) == DEM_ERR_BAD_BOND && dem_get_stats(s, &e) == DEM_ERR_BAD_BOND,
          "read-backs refuse it");
    w.bj[3] = save_j;
    CHECK(dem_prepare(s) == DEM_OK && dem_step(s, 0.01) == DEM_OK, "prepared and stepped");
    /* changed between steps: the step skips it and says so */
    w.bj[3] = 100000000;
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_BAD_BOND, "bond changed to disk 1e8 after dem_prepare: %s", dem_status_message(st));
    w.bj[3] = save_j;
    /* contact entries changed by hand */
    CHECK(dem_prepare(s) == DEM_OK && s->c.n > 0, "prepared, %d listed", s->c.n);
    k = s->c.i[0];
    s->c.i[0] = 100000000;
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_NOT_PREPARED, "contact entry naming disk 1e8: %s", dem_status_message(st));
    s->c.i[0] = k;
    CHECK(dem_prepare(s) == DEM_OK, "prepared");
    d0 = world_digest(&w);
    k = s->c.n;
    s->c.n = s->c.cap + 1000;
    st = dem_step(s, 0.01);
    CHECK(st == DEM_ERR_NOT_PREPARED && dem_get_stats(s, &e) == DEM_ERR_NOT_PREPARED, "c.n beyond c.cap: %s",
          dem_status_message(st));
    s->c.n = k;
    CHECK(world_digest(&w) == d0, "and nothing written");
    s->p.n = w.np - 1;
    CHECK(dem_step(s, 0.01) == DEM_ERR_NOT_PREPARED && world_digest(&w) == d0, "a disk count changed");
    s->p.n = w.np;
    /* radius 0, zero normal: refused, and no step runs */
    w.rad[5] = 0;
    st = dem_prepare(s);
    for (k = 0, ok_steps = 0; k < 100; ++k) ok_steps += dem_step(s, 0.01) == DEM_OK;
    CHECK(st == DEM_ERR_BAD_PARTICLE && ok_steps == 0, "radius 0: dem_prepare %s, %d OK steps",
          dem_status_message(st), ok_steps);
    w.rad[5] = 1;
    w.wny[0] = 0;
    st = dem_prepare(s);
    for (k = 0, ok_steps = 0; k < 100; ++k) ok_steps += dem_step(s, 0.01) == DEM_OK;
    CHECK(st == DEM_ERR_BAD_WALL && ok_steps == 0, "zero wall normal: dem_prepare %s, %d OK steps",
          dem_status_message(st), ok_steps);
    world_free(&w);
}

/* Positions of +-1e308 are finite but their distance is not: a status from
   dem_check and dem_prepare (dem_prepare looped forever sizing its grid). */
static void test_far_positions(void) {
    world w;
    dem_system *s = &w.s;
    long where = -5;
    int st, k;
    for (k = 0; k < 2; ++k) {
        world_alloc(&w, 3, 0, 0, 8);
        set_disk(&w, 0, 0, 0, 1, 1);
        set_disk(&w, 1, k ? 0 : -1e308, k ? -1e308 : 0, 1, 1);
        set_disk(&w, 2, k ? 0 : 1e308, k ? 1e308 : 0, 1, 1);
        st = dem_check(s, &where);
        CHECK(st == DEM_ERR_BAD_STATE && where == 2, "%s = +-1e308: dem_check %s at %ld", k ? "y" : "x",
              dem_status_message(st), where);
        st = dem_prepare(s);
        CHECK(st == DEM_ERR_BAD_STATE, "%s = +-1e308: dem_prepare %s", k ? "y" : "x", dem_status_message(st));
        world_free(&w);
    }
    /* far apart but within range: the grid coarsens; moved by hand to 1e308, the step refuses */
    world_alloc(&w, 2, 0, 0, 8);
    set_disk(&w, 0, -1e300, 0, 1, 1);
    set_disk(&w, 1, 1e300, 0, 1, 1);
    st = dem_prepare(s);
    CHECK(st == DEM_OK && dem_step(s, 0.1) == DEM_OK, "+-1e300: %s", dem_status_message(st));
    s->p.x[0] = (dem_real)-1e308; s->p.x[1] = (dem_real)1e308;
    st = dem_step(s, 0.1);
    CHECK(st == DEM_ERR_BAD_STATE, "moved by hand to +-1e308: dem_step %s", dem_status_message(st));
    world_free(&w);
}

/* The same pair bonded twice, in either order: dem_check says which bond
   repeats (both passed). */
static void test_duplicate_bonds(void) {
    static const int pairs[3][6] = {{0, 1, 1, 2, 1, 0}, {0, 1, 0, 1, 1, 2}, {0, 1, 1, 2, 0, 2}};
    static const long expect[3] = {2, 1, -1};
    int c;
    for (c = 0; c < 3; ++c) {
        world w;
        dem_system *s = &w.s;
        long where = -5;
        int st, k;
        world_alloc(&w, 3, 3, 0, 16);
        set_disk(&w, 0, 0, 0, 1, 1); set_disk(&w, 1, 2, 0, 1, 1); set_disk(&w, 2, 1, sqrt(3.0), 1, 1);
        for (k = 0; k < 3; ++k) { w.bi[k] = pairs[c][2 * k]; w.bj[k] = pairs[c][2 * k + 1]; }
        CHECK(dem_bonds_init(s) == DEM_OK, "bonds_init");
        st = dem_check(s, &where);
        if (expect[c] >= 0) {
            CHECK(st == DEM_ERR_BAD_BOND && where == expect[c], "bonds (%d %d) (%d %d) (%d %d): %s at %ld",
                  pairs[c][0], pairs[c][1], pairs[c][2], pairs[c][3], pairs[c][4], pairs[c][5], dem_status_message(st),
                  where);
            CHECK(dem_prepare(s) == DEM_ERR_BAD_BOND, "dem_prepare refuses it too");
        } else {
            CHECK(st == DEM_OK && where == -1, "three distinct bonds: %s", dem_status_message(st));
        }
        world_free(&w);
    }
    { /* in a lattice: bond 17 made a reversed copy of bond 4 */
        world w;
        long where = -5;
        int st;
        hex_world(&w, 5, 5, 0, 200);
        w.bi[17] = w.bj[4]; w.bj[17] = w.bi[4];
        dem_bonds_init(&w.s);
        st = dem_check(&w.s, &where);
        CHECK(st == DEM_ERR_BAD_BOND && where == 17, "lattice, bond 17 = bond 4 reversed: %s at %ld",
              dem_status_message(st), where);
        world_free(&w);
    }
}

/* dem_step and dem_critical_dt: a dt above the critical step is refused
   with nothing changed (it ran), unless prm.allow_large_dt; the limit follows
   a stiffness changed between steps. One disk (m = 2, r = 0.5) on a floor,
   kn = 100, kt = 50: k = 100, I = m r^2 / 2, dt_crit = min(sqrt(m / k),
   sqrt(I / (k r^2))) = 0.1. */
static void test_dt_limit(void) {
    world w;
    dem_system *s = &w.s;
    double dtc = -1, dtc2 = -1, m = 2, r = 0.5, expect = sqrt(m * r * r / 2 / (100 * r * r));
    unsigned long long d0;
    int st;
    world_alloc(&w, 1, 0, 1, 4);
    set_disk(&w, 0, 0, r - 1e-3, r, m);
    set_wall(&w, 0, 0, 0, 0, 1);
    s->prm.contact_kn = 100; s->prm.contact_kt = 50; s->prm.gravity_y = -1;
    CHECK(dem_critical_dt(s, &dtc) == DEM_OK, "dem_critical_dt");
    CHECK_REL(dtc, expect, 1e-15, "dt_crit = sqrt(I / (k r^2))");
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    d0 = world_digest(&w);
    st = dem_step(s, 1.01 * dtc);
    CHECK(st == DEM_ERR_UNSTABLE && world_digest(&w) == d0, "dt = 1.01 dt_crit: %s", dem_status_message(st));
    st = dem_step(s, dtc);
    CHECK(st == DEM_OK, "dt = dt_crit: %s", dem_status_message(st));
    /* stiffer between steps: the limit halves */
    s->prm.contact_kn = 400;
    dem_critical_dt(s, &dtc2);
    CHECK_REL(dtc2, dtc / 2, 1e-15, "kn x 4: dt_crit / 2");
    d0 = world_digest(&w);
    st = dem_step(s, 0.9 * dtc);
    CHECK(st == DEM_ERR_UNSTABLE && world_digest(&w) == d0, "0.9 of the old limit after kn x 4: %s",
          dem_status_message(st));
    s->prm.allow_large_dt = 1;
    st = dem_step(s, 0.9 * dtc);
    CHECK(st == DEM_OK, "allow_large_dt = 1: %s", dem_status_message(st));
    s->prm.allow_large_dt = 2;
    CHECK(dem_step(s, 0.01) == DEM_ERR_BAD_PARAMS, "allow_large_dt = 2 is refused");
    s->prm.allow_large_dt = 0;
    /* the query's own statuses, *dt untouched */
    dtc2 = -3;
    CHECK(dem_critical_dt(s, NULL) == DEM_ERR_INVALID_ARGUMENT && dem_critical_dt(NULL, &dtc2) == DEM_ERR_INVALID_ARGUMENT,
          "NULL arguments");
    w.mass[0] = (dem_real)NAN;
    CHECK(dem_critical_dt(s, &dtc2) == DEM_ERR_BAD_PARTICLE && dtc2 == -3, "a NaN mass: DEM_ERR_BAD_PARTICLE");
    w.mass[0] = 2;
    s->prm.contact_kn = NAN;
    CHECK(dem_critical_dt(s, &dtc2) == DEM_ERR_BAD_PARAMS && dtc2 == -3, "a NaN stiffness: DEM_ERR_BAD_PARAMS");
    world_free(&w);
}

/* A critical step that underflows: a disk of mass 5e-324 on springs of 1e4
   (m / k is 0 in double). dem_critical_dt said DEM_OK with dt = 0, and
   dem_step then refused every dt as "above dem_critical_dt". Now both say
   that the limit underflows, nothing written; allow_large_dt still steps. */
static void test_dt_underflow(void) {
    world w;
    dem_system *s = &w.s;
    double dtc = -3;
    unsigned long long d0;
    int st;
    world_alloc(&w, 1, 0, 0, 4);
    set_disk(&w, 0, 0, 0, 1, 4.9406564584124654e-324);
    w.inertia[0] = 0.5;
    s->prm.contact_kn = 1e4;
    st = dem_critical_dt(s, &dtc);
    CHECK(st == DEM_ERR_NO_STABLE_STEP && dtc == -3, "dem_critical_dt: %s, dt %g", dem_status_message(st), dtc);
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    d0 = world_digest(&w);
    st = dem_step(s, 1e-300);
    CHECK(st == DEM_ERR_NO_STABLE_STEP && world_digest(&w) == d0, "dem_step(1e-300): %s, nothing changed",
          dem_status_message(st));
    s->prm.allow_large_dt = 1;
    st = dem_step(s, 1e-3);
    CHECK(st == DEM_OK, "allow_large_dt = 1: %s", dem_status_message(st));
    /* the inertia alone: I / (k r^2) underflows, m / k does not */
    s->prm.allow_large_dt = 0;
    w.mass[0] = 1; w.inertia[0] = (dem_real)4.9406564584124654e-324;
    dtc = -3;
    st = dem_critical_dt(s, &dtc);
    CHECK(st == DEM_ERR_NO_STABLE_STEP && dtc == -3, "an inertia of 5e-324: %s", dem_status_message(st));
    w.inertia[0] = 0.5;
    st = dem_critical_dt(s, &dtc);
    CHECK(st == DEM_OK && fabs(dtc - sqrt(0.5 / 1e4)) < 1e-17, "m = 1, I = 1/2, r = 1, k = 1e4: dt_crit = sqrt(I / (k r^2)) (%s, %.17g)",
          dem_status_message(st), dtc);
    world_free(&w);
}

/* Forces that overflow on finite inputs: a status, never DEM_OK with an
   infinite force (a fixed disk pressed into a velocity-driven wall with
   kn = 1e308 gave DEM_OK with fy = inf on both). */
static void test_nonfinite_forces(void) {
    world w;
    dem_system *s = &w.s;
    int st1, st2;
    world_alloc(&w, 1, 0, 1, 4);
    set_disk(&w, 0, 0, 5, 10, 1);
    w.flag[0] = DEM_FIXED;
    set_wall(&w, 0, 0, 0, 0, 1);
    s->prm.contact_kn = 1e308; s->prm.contact_kt = 0;
    s->prm.allow_large_dt = 1; /* k r^2 overflows too: dt_crit is 0 */
    CHECK(dem_check(s, NULL) == DEM_OK, "finite inputs pass dem_check");
    st1 = dem_prepare(s);
    st2 = dem_step(s, 1e-200);
    CHECK(st1 == DEM_ERR_NON_FINITE && st2 != DEM_OK, "kn 1e308, overlap 5: dem_prepare %s, dem_step %s",
          dem_status_message(st1), dem_status_message(st2));
    world_free(&w);
}

/* dem_check between steps writes only scratch: a run that calls it every
   step ends bit for bit where one that does not ends. */
static void test_check_between_steps(void) {
    double a[2 * 36], b[2 * 36];
    int pass, i, k, ok = 1, np = 0;
    for (pass = 0; pass < 2; ++pass) {
        world w;
        dem_system *s = &w.s;
        double dt;
        hex_world(&w, 6, 6, 2, 600);
        set_wall(&w, 0, 0, 0, 0, 1); set_wall(&w, 1, 0, 1 + 5 * sqrt(3.0) + 1, 0, -1);
        s->w.vy[0] = 0.01; s->w.vy[1] = -0.01;
        s->prm.bond_kn = 1; s->prm.bond_ks = 0.5; s->prm.bond_kb = 0.05; s->prm.bond_tensile_strength = 2e-3;
        s->prm.skin = 0.05;
        dt = 0.1 * crit_dt(s);
        ok &= dem_prepare(s) == DEM_OK;
        for (k = 0; k < 2000 && ok; ++k) {
            ok &= dem_step(s, dt) == DEM_OK;
            if (pass) ok &= dem_check(s, NULL) == DEM_OK;
        }
        np = w.np;
        for (i = 0; i < w.np; ++i) {
            (pass ? b : a)[2 * i] = s->p.x[i];
            (pass ? b : a)[2 * i + 1] = s->p.y[i];
        }
        if (pass) printf("  2000 steps, %ld rebuilds, %ld bonds broken, dem_check after every step\n", s->rebuilds,
                         s->n_broken_total);
        world_free(&w);
    }
    CHECK(ok, "steps and checks OK");
    CHECK(np == 33 && memcmp(a, b, sizeof(double) * 2 * (size_t)np) == 0, "dem_check between steps changed the run");
}

/* dem_check_unbonded validates a scene before dem_bonds_init (whose rest
   lengths dem_check requires); dem_get_stats reads back the counters. */
static void test_unbonded_check_and_stats(void) {
    world w;
    dem_system *s = &w.s;
    dem_stats e;
    long where = -5;
    int st, k;
    world_alloc(&w, 3, 2, 0, 16);
    set_disk(&w, 0, 0, 0, 1, 1); set_disk(&w, 1, 2, 0, 1, 1); set_disk(&w, 2, 4, 0, 1, 1);
    w.bi[0] = 0; w.bj[0] = 1; w.bi[1] = 1; w.bj[1] = 2;
    st = dem_check(s, &where);
    CHECK(st == DEM_ERR_BAD_BOND && where == 0, "before dem_bonds_init: dem_check %s at %ld", dem_status_message(st),
          where);
    st = dem_check_unbonded(s, &where);
    CHECK(st == DEM_OK && where == -1, "before dem_bonds_init: dem_check_unbonded %s", dem_status_message(st));
    w.bj[1] = 0; /* (1, 0) repeats (0, 1): found before bonding too */
    CHECK(dem_check_unbonded(s, &where) == DEM_ERR_BAD_BOND && where == 1, "a duplicate before bonding");
    w.bj[1] = 2;
    CHECK(dem_bonds_init(s) == DEM_OK && dem_check(s, &where) == DEM_OK, "after dem_bonds_init: dem_check OK");
    s->p.vx[2] = 0.1;
    s->b.broken[1] = 1; /* disks 1 and 2 touch as unbonded disks */
    s->p.x[2] = (dem_real)3.9;
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    for (k = 0; k < 10; ++k) dem_step(s, 0.01);
    st = dem_get_stats(s, &e);
    CHECK(st == DEM_OK && e.n_touching == s->n_touching && e.n_touching == 1 && e.rebuilds == s->rebuilds &&
              e.n_broken_total == s->n_broken_total && e.t == s->t && e.contact > 0 && e.bond > 0,
          "stats: %s, touching %d, rebuilds %ld, t %g, contact energy %g", dem_status_message(st), e.n_touching,
          e.rebuilds, e.t, e.contact);
    CHECK(dem_get_stats(s, NULL) == DEM_ERR_INVALID_ARGUMENT && dem_get_stats(NULL, &e) == DEM_ERR_INVALID_ARGUMENT,
          "stats of NULL");
    world_free(&w);
}

/* ---- threads ----------------------------------------------------------------- */

/* A bonded 70 x 70 sample (4865 disks, 14326 bonds: every pass is split
   among the threads) crushed between two plates fast enough that bonds
   break and the list is rebuilt; the digest of everything dem.h wrote after
   400 steps, on nthreads threads. */
static unsigned long long crush_digest(int nthreads, long *broken, long *rebuilds) {
    world w;
    dem_system *s = &w.s;
    unsigned long long d;
    double dt;
    int i, k, st = DEM_OK;
#ifdef _OPENMP
    omp_set_num_threads(nthreads);
#else
    (void)nthreads;
#endif
    hex_world(&w, 70, 70, 2, 4 * 4865 + 4 * 70 + 64);
    set_wall(&w, 0, 0, 0, 0, 1); set_wall(&w, 1, 0, 1 + 69 * sqrt(3.0) + 1, 0, -1);
    s->w.vy[0] = 0.02; s->w.vy[1] = -0.02;
    s->prm.bond_kn = 1; s->prm.bond_ks = 0.5; s->prm.bond_kb = 0.05;
    s->prm.bond_tensile_strength = 4e-3; s->prm.bond_shear_strength = 4e-3;
    s->prm.contact_kn = 1; s->prm.contact_kt = 0.5; s->prm.friction = 0.5; s->prm.wall_friction = 0.3;
    s->prm.restitution = 0.7; s->prm.local_damping = 0.1; s->prm.viscous_damping = 0.01; s->prm.skin = 0.05;
    for (i = 0; i < w.np; ++i) s->p.omega[i] = (dem_real)(0.01 * ((i * 7) % 5 - 2));
    dt = 0.1 * crit_dt(s);
    CHECK(dem_prepare(s) == DEM_OK, "prepare");
    for (k = 0; k < 400 && st == DEM_OK; ++k) st = dem_step(s, dt);
    CHECK(st == DEM_OK, "%d threads: step %d: %s", nthreads, k, dem_status_message(st));
    *broken = s->n_broken_total; *rebuilds = s->rebuilds;
    d = world_digest(&w);
    world_free(&w);
    return d;
}

static void test_threads(void) {
#ifdef _OPENMP
    long b1, r1, b2, r2;
    unsigned long long d1 = crush_digest(1, &b1, &r1), d2 = crush_digest(2, &b2, &r2);
    printf("  4865 disks, 400 steps: %ld bonds broken, %ld rebuilds; digests %016llx (1 thread) %016llx (2)\n",
           b1, r1, d1, d2);
    CHECK(b1 > 100 && r1 > 2, "the run breaks bonds (%ld) and rebuilds the list (%ld)", b1, r1);
    CHECK(d1 == d2 && b1 == b2 && r1 == r2, "1 and 2 threads end alike");
#else
    long b, r;
    unsigned long long d = crush_digest(1, &b, &r);
    printf("  built without OpenMP (-fopenmp): one run, %ld bonds broken, %ld rebuilds, digest %016llx\n", b, r, d);
    CHECK(b > 100 && r > 2, "the run breaks bonds (%ld) and rebuilds the list (%ld)", b, r);
#endif
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "threads") == 0) { /* tests/test_threads.sh: this test alone */
        RUN(test_threads);
        return check_summary();
    }
    RUN(test_elastic_lattice);
    RUN(test_conservation);
    RUN(test_bond_strength);
    RUN(test_coulomb_slide);
    RUN(test_grid_brute_force);
    RUN(test_force_wall);
    RUN(test_capacity);
    RUN(test_invalid_input);
    RUN(test_blow_up);
    RUN(test_random_pack);
    RUN(test_random_pack_few);
    RUN(test_external_force);
    RUN(test_feature_switches);
    RUN(test_tracked_bond_angle);
    RUN(test_work_sizes);
    RUN(test_prepare_unchecked);
    RUN(test_far_positions);
    RUN(test_duplicate_bonds);
    RUN(test_dt_limit);
    RUN(test_dt_underflow);
    RUN(test_nonfinite_forces);
    RUN(test_check_between_steps);
    RUN(test_unbonded_check_and_stats);
    RUN(test_threads);
    return check_summary();
}
