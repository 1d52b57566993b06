/* test_lbm3d_coupling.c - lbm.h's 3D coupling calls (lbm_release_capacity3d,
   lbm_release3d, lbm_sample3d, lbm_cover_cell3d) against an independent
   computation here: every cell of the grid visited, its nearest-image distance
   to the sphere's centre, the cells within r + reach that are fluid-like and not
   wholly covered, weights 1 - eps; the density increments of lbm_release3d and
   the weighted means of lbm_sample3d against those; the periodic wrap and the
   clipped non-periodic faces; the centre cell when no cell centre lies within
   reach; the budget mass = mass0 + added - removed - outflow over steps with
   outflow faces, sources and covered cells; every refusal with a state hash
   showing nothing was written. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "lbm.h"

enum { N = 12, NC = N * N * N };

typedef struct scene {
    lbm_grid3d g;
    lbm_spheres3d s;
    unsigned char type[NC];
    lbm_real frac[NC];
    int owner[NC];
    lbm_real x[2], y[2], z[2], r[2];
    lbm_real fx[2], fy[2], fz[2], tx[2], ty[2], tz[2];
} scene;

static double rho_of(const lbm_grid3d *g, long c) {
    lbm_real f[19];
    double r = 0;
    int i;
    lbm_populations3d(g, c, f);
    for (i = 0; i < 19; ++i) r += (double)f[i];
    return r;
}

/* FNV-1a over every population, the type array and the budgets */
static uint64_t state_hash(const scene *sc) {
    uint64_t h = 1469598103934665603ULL;
    const unsigned char *p;
    size_t k;
    long c;
    lbm_real f[19];
    double b[8];
    for (c = 0; c < NC; ++c) {
        lbm_populations3d(&sc->g, c, f);
        p = (const unsigned char *)f;
        for (k = 0; k < sizeof f; ++k) h = (h ^ p[k]) * 1099511628211ULL;
    }
    for (k = 0; k < NC; ++k) h = (h ^ sc->type[k]) * 1099511628211ULL;
    b[0] = sc->g.added; b[1] = sc->g.removed;
    for (k = 0; k < 6; ++k) b[2 + k] = sc->g.outflow[k];
    p = (const unsigned char *)b;
    for (k = 0; k < sizeof b; ++k) h = (h ^ p[k]) * 1099511628211ULL;
    return h;
}

/* a 12^3 grid, the faces given (periodic or not), a density field that varies, one or
   two spheres mapped */
static void setup(scene *sc, int periodic, int ns, const double *xyzr) {
    static lbm_real rho[NC], ux[NC], uy[NC], uz[NC];
    int c, k;
    memset(sc, 0, sizeof *sc);
    sc->g = lbm_default_grid3d();
    sc->g.work_bytes = lbm_work_bytes3d(N, N, N);
    sc->g.work = malloc(sc->g.work_bytes);
    lbm_attach3d(&sc->g, N, N, N, sc->type);
    sc->g.tau = (lbm_real)0.9;
    if (!periodic) {
        for (k = 0; k < 4; ++k) sc->g.face[k].kind = LBM_FACE_OUTFLOW;
        sc->g.face[4].kind = sc->g.face[5].kind = LBM_FACE_WALL;
    }
    for (c = 0; c < NC; ++c) {
        int i = c % N, j = (c / N) % N, kk = c / (N * N);
        rho[c] = (lbm_real)(1 + 0.01 * i + 0.003 * j * kk - 0.002 * kk);
        ux[c] = uy[c] = uz[c] = 0;
    }
    lbm_init_equilibrium3d(&sc->g, rho, ux, uy, uz);
    sc->s = lbm_default_spheres3d();
    sc->s.n = ns;
    for (k = 0; k < ns; ++k) {
        sc->x[k] = (lbm_real)xyzr[4 * k]; sc->y[k] = (lbm_real)xyzr[4 * k + 1];
        sc->z[k] = (lbm_real)xyzr[4 * k + 2]; sc->r[k] = (lbm_real)xyzr[4 * k + 3];
    }
    sc->s.x = sc->x; sc->s.y = sc->y; sc->s.z = sc->z; sc->s.r = sc->r;
    sc->s.fx = sc->fx; sc->s.fy = sc->fy; sc->s.fz = sc->fz;
    sc->s.tx = sc->tx; sc->s.ty = sc->ty; sc->s.tz = sc->tz;
    lbm_psm_map3d(&sc->g, &sc->s, sc->type, sc->frac, sc->owner);
}

/* the independent neighbourhood: weight of every cell for sphere q (0: not in it) */
static double weights(const scene *sc, int periodic, int q, double reach, double *w) {
    double R = (double)sc->r[q] + reach, ws = 0;
    int c;
    for (c = 0; c < NC; ++c) {
        int ii[3], a;
        double d2 = 0, X[3];
        ii[0] = c % N; ii[1] = (c / N) % N; ii[2] = c / (N * N);
        X[0] = (double)sc->x[q]; X[1] = (double)sc->y[q]; X[2] = (double)sc->z[q];
        for (a = 0; a < 3; ++a) {
            double d = ii[a] - X[a];
            if (periodic) d -= N * floor(d / N + 0.5);
            d2 += d * d;
        }
        w[c] = 0;
        if (d2 > R * R || sc->type[c] == LBM_SOLID) continue;
        if (sc->type[c] == LBM_PARTIAL && !((double)sc->frac[c] < 1)) continue;
        w[c] = 1 - (sc->type[c] == LBM_PARTIAL ? (double)sc->frac[c] : 0);
        ws += w[c];
    }
    return ws;
}

static void release_case(int periodic, const double *xyzr, const char *what) {
    static scene sc;
    static double w[NC], before[NC];
    static long cell[NC * 2];
    static lbm_real dm[NC * 2];
    lbm_real amount[1] = {(lbm_real)0.37};
    double ws, worst = 0;
    size_t cap;
    lbm_stats s0, s1;
    int c, st, n = 0;
    setup(&sc, periodic, 1, xyzr);
    ws = weights(&sc, periodic, 0, 1, w);
    for (c = 0; c < NC; ++c) { before[c] = rho_of(&sc.g, c); n += w[c] > 0; }
    cap = lbm_release_capacity3d(&sc.g, &sc.s, 1);
    CHECK(cap >= (size_t)n && cap <= NC, "%s: capacity %zu for %d cells", what, cap, n);
    lbm_get_stats3d(&sc.g, &s0);
    st = lbm_release3d(&sc.g, &sc.s, 1, amount, cell, dm, cap);
    CHECK(st == LBM_OK, "%s: release %s", what, lbm_status_message(st));
    for (c = 0; c < NC; ++c) {
        double d = rho_of(&sc.g, c) - before[c] - (w[c] > 0 ? 0.37 * w[c] / ws : 0);
        if (fabs(d) > worst) worst = fabs(d);
    }
    lbm_get_stats3d(&sc.g, &s1);
    CHECK(n > 10 && worst <= 1e-14, "%s: every cell's increment = amount w / sum w (%d cells, worst %.2e)", what, n, worst);
    CHECK_NEAR(sc.g.added, (double)amount[0], 1e-15, "added = the amount");
    CHECK_NEAR(s1.mass - s0.mass, (double)amount[0], 1e-12, "the grid's mass rises by the amount");
    free(sc.g.work);
}

static void test_release(void) {
    double a[4] = {5.3, 6.1, 4.7, 2.2}, b[4] = {0.2, 11.8, 6.4, 1.7}, d[4] = {0.6, 5.2, 11.1, 1.9};
    release_case(1, a, "inside, periodic");
    release_case(1, b, "across the periodic wrap");
    release_case(0, d, "clipped by outflow and wall faces");
}

static void test_sample(void) {
    static scene sc;
    static double w[NC];
    double xyzr[8] = {5.3, 6.1, 4.7, 2.2, 11.6, 0.3, 10.9, 1.4};
    unsigned char active[2] = {1, 1};
    lbm_real ex[2];
    int q, c, st;
    setup(&sc, 1, 2, xyzr);
    st = lbm_sample3d(&sc.g, &sc.s, 1, 1, NULL, ex);
    CHECK(st == LBM_OK, "sample %s", lbm_status_message(st));
    for (q = 0; q < 2; ++q) {
        double ws = weights(&sc, 1, q, 1, w), acc = 0;
        for (c = 0; c < NC; ++c) acc += w[c] * (rho_of(&sc.g, c) - 1);
        CHECK_NEAR((double)ex[q], acc / ws, 1e-15, "sample = the weighted mean of rho - rho0");
    }
    active[0] = 0;
    ex[0] = 7;
    st = lbm_sample3d(&sc.g, &sc.s, 1, 1, active, ex);
    CHECK(st == LBM_OK && ex[0] == 0 && ex[1] != 0, "an inactive sphere gets 0 (%g)", (double)ex[0]);
    free(sc.g.work);
}

/* no cell centre within r + reach: the cell holding the centre takes it all */
static void test_centre_cell(void) {
    static scene sc;
    static long cell[64];
    static lbm_real dm[64];
    double xyzr[4] = {5.5, 5.5, 5.5, 0.4};
    lbm_real amount[1] = {(lbm_real)0.25}, ex[1];
    long c6 = 6 + N * (6 + N * 6);
    double r0;
    int st;
    setup(&sc, 1, 1, xyzr);
    r0 = rho_of(&sc.g, c6);
    st = lbm_release3d(&sc.g, &sc.s, 0, amount, cell, dm, lbm_release_capacity3d(&sc.g, &sc.s, 0));
    CHECK(st == LBM_OK && fabs(rho_of(&sc.g, c6) - r0 - 0.25) <= 1e-15, "the centre cell (6, 6, 6) takes the amount");
    st = lbm_sample3d(&sc.g, &sc.s, 0, 1, NULL, ex);
    CHECK(st == LBM_OK && fabs((double)ex[0] - (rho_of(&sc.g, c6) - 1)) <= 1e-15, "and is sampled");
    free(sc.g.work);
}

/* mass = mass0 + added - removed - outflow over steps with sources, outflow faces and
   cells covered */
static void test_budget(void) {
    static scene sc;
    static long cell[2 * NC];
    static lbm_real dm[2 * NC];
    double xyzr[8] = {5.3, 6.1, 4.7, 2.2, 8.5, 3.0, 7.0, 1.3}, m0, out = 0, worst = 0;
    lbm_real amount[2] = {(lbm_real)0.02, (lbm_real)-0.005};
    lbm_stats s;
    int t, k, st = LBM_OK;
    setup(&sc, 0, 2, xyzr);
    lbm_get_stats3d(&sc.g, &s);
    m0 = s.mass;
    for (t = 0; t < 40 && st == LBM_OK; ++t) {
        st = lbm_release3d(&sc.g, &sc.s, 1, amount, cell, dm, 2 * NC);
        if (st == LBM_OK && t % 10 == 0) { /* the layer z = 1 + t/10 covered, its gas handed up */
            int i, j, z = 1 + t / 10;
            for (j = 0; j < N && st == LBM_OK; ++j)
                for (i = 0; i < N && st == LBM_OK; ++i) {
                    long c = i + N * (j + N * z);
                    if (sc.type[c] != LBM_SOLID && sc.type[c + N * N] != LBM_SOLID)
                        st = lbm_cover_cell3d(&sc.g, sc.type, c, c + N * N, 1);
                }
        }
        if (st == LBM_OK) st = lbm_psm_map3d(&sc.g, &sc.s, sc.type, sc.frac, sc.owner);
        if (st == LBM_OK) st = lbm_step3d(&sc.g);
        for (k = 0, out = 0; k < 6; ++k) out += sc.g.outflow[k];
        lbm_get_stats3d(&sc.g, &s);
        if (fabs(s.mass - (m0 + sc.g.added - sc.g.removed - out)) > worst)
            worst = fabs(s.mass - (m0 + sc.g.added - sc.g.removed - out));
    }
    CHECK(st == LBM_OK, "40 steps: %s", lbm_status_message(st));
    CHECK(sc.g.removed > 100 && out != 0 && worst <= 1e-12 * m0,
          "mass = mass0 + added - removed - outflow (removed %.4g, outflow %.3g, worst %.2e)", sc.g.removed, out, worst);
    free(sc.g.work);
}

static void test_cover(void) {
    static scene sc;
    static unsigned char other[NC];
    double xyzr[4] = {5.3, 6.1, 4.7, 2.2}, rc, rt;
    long c = 1 + N * (1 + N * 1), to = 2 + N * (1 + N * 1);
    lbm_real f[19];
    uint64_t h;
    int st, i, zero = 1;
    setup(&sc, 1, 1, xyzr);
    rc = rho_of(&sc.g, c);
    rt = rho_of(&sc.g, to);
    h = state_hash(&sc);
    CHECK(lbm_cover_cell3d(&sc.g, sc.type, c, c, 1) == LBM_ERR_INVALID_ARGUMENT, "cell == to refused");
    CHECK(lbm_cover_cell3d(&sc.g, other, c, to, 1) == LBM_ERR_INVALID_ARGUMENT, "a type array not g.type refused");
    CHECK(lbm_cover_cell3d(&sc.g, sc.type, c, NC, 1) == LBM_ERR_INVALID_ARGUMENT, "to out of range refused");
    CHECK(lbm_cover_cell3d(&sc.g, sc.type, c, to, (lbm_real)NAN) == LBM_ERR_NON_FINITE, "a NaN drop refused");
    CHECK(lbm_cover_cell3d(NULL, sc.type, c, to, 1) == LBM_ERR_INVALID_ARGUMENT, "a NULL grid refused");
    CHECK(state_hash(&sc) == h, "the refusals wrote nothing");
    st = lbm_cover_cell3d(&sc.g, sc.type, c, to, 1);
    lbm_populations3d(&sc.g, c, f);
    for (i = 0; i < 19; ++i) zero &= f[i] == 0;
    CHECK(st == LBM_OK && sc.type[c] == LBM_SOLID && zero, "the covered cell is solid, its populations 0");
    CHECK_NEAR(sc.g.removed, rc, 1e-16, "removed = the covered cell's mass");
    CHECK_NEAR(rho_of(&sc.g, to) - rt, rc - 1, 1e-15, "the cell inward takes rho - drop");
    CHECK_NEAR(sc.g.added, rc - 1, 1e-16, "added = rho - drop");
    h = state_hash(&sc);
    CHECK(lbm_cover_cell3d(&sc.g, sc.type, c, to, 1) == LBM_ERR_INVALID_ARGUMENT, "a solid cell refused");
    CHECK(lbm_cover_cell3d(&sc.g, sc.type, to, c, 1) == LBM_ERR_INVALID_ARGUMENT, "a solid target refused");
    CHECK(state_hash(&sc) == h, "nothing written");
    free(sc.g.work);
}

static void test_refusals(void) {
    static scene sc;
    static long cell[NC];
    static lbm_real dm[NC];
    double xyzr[8] = {5.3, 6.1, 4.7, 2.2, 8.0, 8.0, 8.0, 1.0};
    lbm_real amount[2] = {(lbm_real)0.1, 0}, ex[2], bad[2];
    lbm_spheres3d s2;
    size_t cap;
    uint64_t h;
    setup(&sc, 1, 2, xyzr);
    cap = lbm_release_capacity3d(&sc.g, &sc.s, 1);
    h = state_hash(&sc);
    CHECK(lbm_release_capacity3d(&sc.g, &sc.s, -1) == 0 && lbm_release_capacity3d(NULL, &sc.s, 1) == 0 &&
          lbm_release_capacity3d(&sc.g, NULL, 1) == 0 && lbm_release_capacity3d(&sc.g, &sc.s, (lbm_real)NAN) == 0,
          "capacity 0 for invalid arguments");
    CHECK(lbm_release3d(&sc.g, &sc.s, 1, amount, cell, dm, 5) == LBM_ERR_CAPACITY, "a short list: CAPACITY");
    CHECK(lbm_release3d(&sc.g, &sc.s, -1, amount, cell, dm, cap) == LBM_ERR_INVALID_ARGUMENT, "a negative reach");
    CHECK(lbm_release3d(&sc.g, &sc.s, (lbm_real)NAN, amount, cell, dm, cap) == LBM_ERR_NON_FINITE, "a NaN reach");
    CHECK(lbm_release3d(&sc.g, &sc.s, 1, NULL, cell, dm, cap) == LBM_ERR_INVALID_ARGUMENT, "no amounts");
    CHECK(lbm_release3d(&sc.g, NULL, 1, amount, cell, dm, cap) == LBM_ERR_INVALID_ARGUMENT, "no spheres");
    bad[0] = (lbm_real)NAN; bad[1] = 0;
    CHECK(lbm_release3d(&sc.g, &sc.s, 1, bad, cell, dm, cap) == LBM_ERR_NON_FINITE, "a NaN amount");
    s2 = sc.s;
    s2.z = bad; /* sphere 0's centre NaN: refused where it releases, not where it does not */
    CHECK(lbm_release3d(&sc.g, &s2, 1, amount, cell, dm, cap) == LBM_ERR_NON_FINITE, "a NaN centre");
    CHECK(state_hash(&sc) == h, "the refusals wrote nothing");
    bad[0] = 0; bad[1] = (lbm_real)NAN;
    CHECK(lbm_release3d(&sc.g, &s2, 1, amount, cell, dm, cap) == LBM_OK, "a NaN centre that releases nothing");
    h = state_hash(&sc);
    s2 = sc.s;
    bad[0] = -1; bad[1] = 1;
    s2.r = bad;
    CHECK(lbm_release3d(&sc.g, &s2, 1, amount, cell, dm, cap) == LBM_ERR_INVALID_ARGUMENT, "a negative radius");
    CHECK(lbm_sample3d(&sc.g, &s2, 1, 1, NULL, ex) == LBM_ERR_INVALID_ARGUMENT, "sample: a negative radius");
    CHECK(lbm_sample3d(&sc.g, &sc.s, 1, (lbm_real)NAN, NULL, ex) == LBM_ERR_NON_FINITE, "sample: a NaN rho0");
    CHECK(lbm_sample3d(&sc.g, &sc.s, 1, 1, NULL, NULL) == LBM_ERR_INVALID_ARGUMENT, "sample: no output");
    {   /* rho - rho0 summed over a neighbourhood beyond the largest real: refused, every
           excess 0 (not the infinity of the mean, nor the first sphere's value alone) */
        lbm_real keep[2] = {(lbm_real)7, (lbm_real)7};
        lbm_real huge = sizeof(lbm_real) == sizeof(float) ? (lbm_real)FLT_MAX : (lbm_real)DBL_MAX;
        int st = lbm_sample3d(&sc.g, &sc.s, 1, -huge, NULL, keep);
        CHECK(st == LBM_ERR_NON_FINITE && keep[0] == 0 && keep[1] == 0, "sample: a mean beyond the largest real (%s)",
              lbm_status_message(st));
    }
    CHECK(state_hash(&sc) == h, "the refusals wrote nothing");
    {   /* every cell around sphere 0 solid: NO_FLUID, nothing written */
        int c;
        double added;
        for (c = 0; c < NC; ++c) sc.type[c] = LBM_SOLID;
        added = sc.g.added;
        h = state_hash(&sc);
        CHECK(lbm_release3d(&sc.g, &sc.s, 1, amount, cell, dm, cap) == LBM_ERR_NO_FLUID, "no fluid: NO_FLUID");
        CHECK(state_hash(&sc) == h && sc.g.added == added, "nothing written");
        CHECK(lbm_sample3d(&sc.g, &sc.s, 1, 1, NULL, ex) == LBM_OK && ex[0] == 0, "no fluid: the sample is 0");
    }
    free(sc.g.work);
}

int main(void) {
    RUN(test_release);
    RUN(test_sample);
    RUN(test_centre_cell);
    RUN(test_cover);
    RUN(test_budget);
    RUN(test_refusals);
    return check_summary();
}
