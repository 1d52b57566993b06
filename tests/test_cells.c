/* test_cells.c - Laguerre cells, the conductances built from them, and Crank's sphere.

   References, all independent of the code under test:
     - closed forms of the hexagonal, square, simple cubic, FCC and BCC cells;
     - the divergence identities sum A_f n_f = 0 and sum A_f n_f (x_f - x_i)^T = V I,
       and the domain's measure (box, corners cut by planes: closed forms);
     - brute force: each cell's measure by sampling points and giving each to its least
       power distance (all particles, no grid), with the binomial error of the count;
       2D faces exactly by intersecting the radical line with every other particle's
       half-plane; 3D faces by sampling points in the radical plane;
     - the candidate pairs against the O(n^2) list;
     - the sphere: a method-of-lines solution of u_t = u_rr (u = r c) with GSL's msbdf,
       Richardson-extrapolated; GSL's Brent root for the half time; each series against
       the other and against long-double sums. */
#define _POSIX_C_SOURCE 200809L /* fork, alarm: the calls that must return are run in a child */
#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_roots.h>

#include "coaldiff.h"
#define TEST_PI 3.14159265358979323846
#include "check.h"

/* ======================================================================== */
/* helpers                                                                    */
/* ======================================================================== */

static unsigned long long rng_state = 12345;
static double urand(void) { /* splitmix64 */
    unsigned long long z = (rng_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) { fprintf(stderr, "out of memory\n"); exit(2); }
    return p;
}

typedef struct scene {
    int dim, n, np;
    double *x, *y, *z, *r;
    int *pi, *pj;
    double lo[3], hi[3], rc;
    int nplanes;
    double planes[3 * 128];
    cd_cells_spec s;
    cd_cells_out o;
    void *w;
    size_t wb;
    int st;
    long where;
} scene;

/* n particles, all at the origin with radius 0, in the unit box */
static void scene_init(scene *sc, int dim, int n) {
    memset(sc, 0, sizeof *sc);
    sc->dim = dim;
    sc->n = n;
    sc->x = xmalloc(sizeof(double) * (size_t)n);
    sc->y = xmalloc(sizeof(double) * (size_t)n);
    sc->z = xmalloc(sizeof(double) * (size_t)n);
    sc->r = xmalloc(sizeof(double) * (size_t)n);
    memset(sc->x, 0, sizeof(double) * (size_t)n);
    memset(sc->y, 0, sizeof(double) * (size_t)n);
    memset(sc->z, 0, sizeof(double) * (size_t)n);
    memset(sc->r, 0, sizeof(double) * (size_t)n);
    sc->lo[0] = sc->lo[1] = sc->lo[2] = 0;
    sc->hi[0] = sc->hi[1] = sc->hi[2] = 1;
    sc->rc = HUGE_VAL;
}

static void scene_free_out(scene *sc) {
    free(sc->o.measure); free(sc->o.face); free(sc->o.h_i); free(sc->o.h_j); free(sc->o.face_centroid);
    free(sc->o.bf_particle); free(sc->o.bf_plane); free(sc->o.bf_face); free(sc->o.bf_h); free(sc->o.bf_centroid);
    free(sc->w);
    memset(&sc->o, 0, sizeof sc->o);
    sc->w = NULL;
}

static void scene_free(scene *sc) {
    scene_free_out(sc);
    free(sc->x); free(sc->y); free(sc->z); free(sc->r); free(sc->pi); free(sc->pj);
    memset(sc, 0, sizeof *sc);
}

/* candidate pairs closer than rc from cd_cells_pairs (rc = HUGE_VAL: all) */
static int scene_pairs(scene *sc, double rc) {
    size_t pb = cd_cells_pairs_work_bytes(sc->n);
    void *pw = xmalloc(pb);
    int np = -1, st;
    free(sc->pi); free(sc->pj);
    st = cd_cells_pairs(sc->dim, sc->n, sc->x, sc->y, sc->z, rc, 0, NULL, NULL, &np, pw, pb);
    if (st != CD_OK && st != CD_ERR_OUTPUT_CAPACITY) { free(pw); return st; }
    sc->pi = xmalloc(sizeof(int) * (size_t)(np + 1));
    sc->pj = xmalloc(sizeof(int) * (size_t)(np + 1));
    st = cd_cells_pairs(sc->dim, sc->n, sc->x, sc->y, sc->z, rc, np, sc->pi, sc->pj, &sc->np, pw, pb);
    sc->rc = rc;
    free(pw);
    return st;
}

static void scene_spec(scene *sc) {
    int c;
    sc->s = cd_default_cells_spec();
    sc->s.dim = sc->dim;
    sc->s.n = sc->n;
    sc->s.x = sc->x; sc->s.y = sc->y; sc->s.z = sc->dim == 3 ? sc->z : NULL;
    sc->s.r = sc->r;
    sc->s.npairs = sc->np; sc->s.pi = sc->pi; sc->s.pj = sc->pj;
    sc->s.rc = sc->rc;
    for (c = 0; c < 3; ++c) { sc->s.lo[c] = sc->lo[c]; sc->s.hi[c] = sc->hi[c]; }
    sc->s.nplanes = sc->nplanes;
    sc->s.planes = sc->nplanes ? sc->planes : NULL;
}

/* every output, boundary faces with capacity 2 dim n + planes n */
static int scene_compute(scene *sc) {
    int cap = (2 * sc->dim + sc->nplanes) * sc->n + 1, np = sc->np + 1, dim = sc->dim;
    scene_free_out(sc);
    scene_spec(sc);
    sc->o = cd_default_cells_out();
    sc->o.measure = xmalloc(sizeof(double) * (size_t)(sc->n + 1));
    sc->o.face = xmalloc(sizeof(double) * (size_t)np);
    sc->o.h_i = xmalloc(sizeof(double) * (size_t)np);
    sc->o.h_j = xmalloc(sizeof(double) * (size_t)np);
    sc->o.face_centroid = xmalloc(sizeof(double) * (size_t)(dim * np));
    sc->o.bf_cap = cap;
    sc->o.bf_particle = xmalloc(sizeof(int) * (size_t)cap);
    sc->o.bf_plane = xmalloc(sizeof(int) * (size_t)cap);
    sc->o.bf_face = xmalloc(sizeof(double) * (size_t)cap);
    sc->o.bf_h = xmalloc(sizeof(double) * (size_t)cap);
    sc->o.bf_centroid = xmalloc(sizeof(double) * (size_t)(dim * cap));
    sc->wb = cd_cells_work_bytes(&sc->s, &sc->o);
    sc->w = xmalloc(sc->wb);
    sc->st = cd_cells_compute(&sc->s, &sc->o, sc->w, sc->wb, &sc->where);
    return sc->st;
}

/* one cell's faces (cd_cells_cell); returns the status */
static int scene_cell(scene *sc, int i, cd_cells_face *f, int cap, int *nf, double *m) {
    size_t wb;
    void *w;
    int st;
    long where;
    scene_spec(sc);
    wb = cd_cells_work_bytes(&sc->s, NULL);
    w = xmalloc(wb);
    st = cd_cells_cell(&sc->s, i, f, cap, nf, m, w, wb, &where);
    free(w);
    return st;
}

static double pos(const scene *sc, int i, int c) { return c == 0 ? sc->x[i] : c == 1 ? sc->y[i] : sc->z[i]; }

static double dist(const scene *sc, int i, int j) {
    double s = 0;
    int c;
    for (c = 0; c < sc->dim; ++c) s += (pos(sc, i, c) - pos(sc, j, c)) * (pos(sc, i, c) - pos(sc, j, c));
    return sqrt(s);
}

static double power(const scene *sc, int i, const double *p) {
    double s = 0;
    int c;
    for (c = 0; c < sc->dim; ++c) s += (p[c] - pos(sc, i, c)) * (p[c] - pos(sc, i, c));
    return s - sc->r[i] * sc->r[i];
}

/* Random sequential addition of non-overlapping disks/spheres, radius uniform in
   [rmin, rmax], centres at least the radius inside the box, until n are placed. */
static void rsa(scene *sc, double rmin, double rmax) {
    int placed = 0, tries = 0, c;
    while (placed < sc->n && tries < 50000000) {
        double p[3] = {0, 0, 0}, rr = rmin + (rmax - rmin) * urand();
        int j, ok = 1;
        ++tries;
        for (c = 0; c < sc->dim; ++c) p[c] = sc->lo[c] + rr + (sc->hi[c] - sc->lo[c] - 2 * rr) * urand();
        for (j = 0; j < placed && ok; ++j) {
            double d2 = 0;
            for (c = 0; c < sc->dim; ++c) d2 += (p[c] - pos(sc, j, c)) * (p[c] - pos(sc, j, c));
            if (d2 < (rr + sc->r[j]) * (rr + sc->r[j])) ok = 0;
        }
        if (!ok) continue;
        sc->x[placed] = p[0]; sc->y[placed] = p[1]; sc->z[placed] = p[2]; sc->r[placed] = rr;
        ++placed;
    }
    if (placed < sc->n) { fprintf(stderr, "rsa: placed %d of %d\n", placed, sc->n); exit(2); }
}

/* Overlapping random particles (Poisson centres, radii uniform in [rmin, rmax]):
   power cells may be empty and centres may lie outside their cells. */
static void poisson(scene *sc, double rmin, double rmax) {
    int i, c;
    for (i = 0; i < sc->n; ++i) {
        double p[3] = {0, 0, 0};
        for (c = 0; c < sc->dim; ++c) p[c] = sc->lo[c] + (sc->hi[c] - sc->lo[c]) * urand();
        sc->x[i] = p[0]; sc->y[i] = p[1]; sc->z[i] = p[2];
        sc->r[i] = rmin + (rmax - rmin) * urand();
    }
}

static double box_measure(const scene *sc) {
    double v = 1;
    int c;
    for (c = 0; c < sc->dim; ++c) v *= sc->hi[c] - sc->lo[c];
    return v;
}

/* the smallest distance from centre i to the box */
static double wall_dist(const scene *sc, int i) {
    double m = HUGE_VAL;
    int c;
    for (c = 0; c < sc->dim; ++c) {
        double a = pos(sc, i, c) - sc->lo[c], b = sc->hi[c] - pos(sc, i, c);
        if (a < m) m = a;
        if (b < m) m = b;
    }
    return m;
}

/* ======================================================================== */
/* lattices                                                                   */
/* ======================================================================== */

/* Checks the interior cells of a lattice scene: measure V, faces at distance d_k
   (k = shells) of area A_k, everything else 0 exactly, h = d/2 and the effective
   diffusivity (1/2V) sum g d^2 e e^T = D_m I. */
static void lattice_check(scene *sc, const char *name, double V, int nshell, const double *ds,
                          const double *As, const int *counts, double margin) {
    double *g = xmalloc(sizeof(double) * (size_t)(sc->np + 1)), worstV = 0, worstA = 0, worstD = 0, worstH = 0;
    int i, k, c, e, bad_zero = 0, bad_count = 0, checked = 0;
    const double Dm = 1.3;
    int *cnt = xmalloc(sizeof(int) * (size_t)sc->n * 8);
    double *D = xmalloc(sizeof(double) * (size_t)sc->n * 9);
    scene_compute(sc);
    CHECK(sc->st == CD_OK, "%s: compute: %s (where %ld)", name, cd_status_message(sc->st), sc->where);
    if (sc->st != CD_OK) return;
    CHECK(cd_cells_links(&sc->s, &sc->o, Dm, g) == CD_OK, "%s: links", name);
    memset(cnt, 0, sizeof(int) * (size_t)sc->n * 8);
    memset(D, 0, sizeof(double) * (size_t)sc->n * 9);
    for (k = 0; k < sc->np; ++k) {
        int a = sc->pi[k], b = sc->pj[k], sh = -1;
        double d = dist(sc, a, b), ev[3];
        if (wall_dist(sc, a) < margin + 1.5 * ds[nshell - 1] || wall_dist(sc, b) < margin + 1.5 * ds[nshell - 1]) continue;
        for (e = 0; e < nshell; ++e)
            if (fabs(d - ds[e]) < 1e-9 * ds[e]) sh = e;
        if (sh < 0) {
            bad_zero += sc->o.face[k] != 0;
            continue;
        }
        if (fabs(sc->o.face[k] - As[sh]) > worstA) worstA = fabs(sc->o.face[k] - As[sh]);
        if (fabs(sc->o.h_i[k] - d / 2) > worstH) worstH = fabs(sc->o.h_i[k] - d / 2);
        if (fabs(sc->o.h_j[k] - d / 2) > worstH) worstH = fabs(sc->o.h_j[k] - d / 2);
        cnt[a * 8 + sh]++;
        cnt[b * 8 + sh]++;
        for (c = 0; c < 3; ++c) ev[c] = (pos(sc, b, c) - pos(sc, a, c)) / d;
        for (c = 0; c < 3; ++c)
            for (e = 0; e < 3; ++e) {
                double t = g[k] * d * d * ev[c] * ev[e];
                D[a * 9 + c * 3 + e] += t;
                D[b * 9 + c * 3 + e] += t;
            }
    }
    for (i = 0; i < sc->n; ++i) {
        if (wall_dist(sc, i) < margin + 2.5 * ds[nshell - 1]) continue;
        ++checked;
        if (fabs(sc->o.measure[i] - V) > worstV) worstV = fabs(sc->o.measure[i] - V);
        for (e = 0; e < nshell; ++e) bad_count += cnt[i * 8 + e] != counts[e];
        for (c = 0; c < sc->dim; ++c)
            for (e = 0; e < sc->dim; ++e) {
                double t = D[i * 9 + c * 3 + e] / (2 * sc->o.measure[i]) - (c == e ? Dm : 0);
                if (fabs(t) > worstD) worstD = fabs(t);
            }
    }
    CHECK(checked >= 8, "%s: %d interior cells checked", name, checked);
    CHECK(worstV <= 1e-14 * V, "%s: cell measure off by %.3g (V = %.6g)", name, worstV, V);
    CHECK(worstA <= 1e-14 * As[0], "%s: face off by %.3g", name, worstA);
    CHECK(worstH <= 1e-15 * ds[0], "%s: h off by %.3g", name, worstH);
    CHECK(bad_zero == 0, "%s: %d faces beyond the shells not exactly 0", name, bad_zero);
    CHECK(bad_count == 0, "%s: %d cells with the wrong number of faces per shell", name, bad_count);
    CHECK(worstD <= 1e-13 * Dm, "%s: (1/2V) sum g d^2 e e^T - D_m I off by %.3g", name, worstD);
    printf("  %-12s %4d interior cells: |dV| %.1e, |dA| %.1e, |dh| %.1e, |D_eff - D_m| %.1e\n", name, checked,
           worstV, worstA, worstH, worstD);
    free(g); free(cnt); free(D);
}

static void test_lattices(void) {
    scene sc;
    int i, j, k, n;
    /* hexagonal disks, d = 1 (radius 1/2): A = 1/sqrt(3), V = sqrt(3)/2, g = D_m/sqrt(3) */
    {
        int nx = 16, ny = 16;
        double hy = sqrt(3.0) / 2, ds[1] = {1}, As[1] = {1 / sqrt(3.0)};
        int counts[1] = {6};
        scene_init(&sc, 2, nx * ny);
        for (j = 0, n = 0; j < ny; ++j)
            for (i = 0; i < nx; ++i, ++n) {
                sc.x[n] = i + (j % 2 ? 0.5 : 0.0);
                sc.y[n] = j * hy;
                sc.r[n] = 0.5;
            }
        sc.lo[0] = -0.5; sc.hi[0] = nx; sc.lo[1] = -hy / 2; sc.hi[1] = ny * hy - hy / 2;
        scene_pairs(&sc, 3.0);
        lattice_check(&sc, "hexagonal", sqrt(3.0) / 2, 1, ds, As, counts, 0.0);
        if (sc.st == CD_OK) { /* the paper's rule: g = D_m / sqrt(3) on every interior link */
            double g[4000], worst = 0;
            cd_cells_links(&sc.s, &sc.o, sqrt(3.0), g);
            for (k = 0; k < sc.np; ++k)
                if (wall_dist(&sc, sc.pi[k]) > 1 && wall_dist(&sc, sc.pj[k]) > 1 && dist(&sc, sc.pi[k], sc.pj[k]) < 1.01)
                    if (fabs(g[k] - 1) > worst) worst = fabs(g[k] - 1);
            CHECK(worst <= 4e-15, "hexagonal: D_m = sqrt(3) gives g = D_p = 1 (off by %.3g)", worst);
        }
        scene_free(&sc);
    }
    /* square disks, d = 1: walls on the cell edges, so every cell is the unit square */
    {
        int nx = 12, ny = 10;
        double ds[1] = {1}, As[1] = {1}, worst = 0, bworst = 0;
        int counts[1] = {4};
        scene_init(&sc, 2, nx * ny);
        for (j = 0, n = 0; j < ny; ++j)
            for (i = 0; i < nx; ++i, ++n) { sc.x[n] = i; sc.y[n] = j; sc.r[n] = 0.5; }
        sc.lo[0] = -0.5; sc.hi[0] = nx - 0.5; sc.lo[1] = -0.5; sc.hi[1] = ny - 0.5;
        scene_pairs(&sc, 2.5); /* diagonal neighbours touch at the vertices: exact 0 */
        lattice_check(&sc, "square", 1, 1, ds, As, counts, 0.0);
        for (i = 0; i < sc.n && sc.st == CD_OK; ++i)
            if (fabs(sc.o.measure[i] - 1) > worst) worst = fabs(sc.o.measure[i] - 1);
        for (k = 0; k < sc.o.n_bfaces && sc.st == CD_OK; ++k)
            if (fabs(sc.o.bf_face[k] - 1) + fabs(sc.o.bf_h[k] - 0.5) > bworst)
                bworst = fabs(sc.o.bf_face[k] - 1) + fabs(sc.o.bf_h[k] - 0.5);
        CHECK(worst <= 1e-15, "square: every cell (walls too) is 1 (off by %.3g)", worst);
        CHECK(sc.o.n_bfaces == 2 * (nx + ny) && bworst <= 1e-15, "square: %d boundary faces (want %d), off by %.3g",
              sc.o.n_bfaces, 2 * (nx + ny), bworst);
        scene_free(&sc);
    }
    /* simple cubic, d = 1: edge and corner neighbours touch at edges and vertices */
    {
        int m = 7;
        double ds[1] = {1}, As[1] = {1};
        int counts[1] = {6}, a, b, c;
        scene_init(&sc, 3, m * m * m);
        for (a = 0, n = 0; a < m; ++a)
            for (b = 0; b < m; ++b)
                for (c = 0; c < m; ++c, ++n) { sc.x[n] = a; sc.y[n] = b; sc.z[n] = c; sc.r[n] = 0.5; }
        for (c = 0; c < 3; ++c) { sc.lo[c] = -0.5; sc.hi[c] = m - 0.5; }
        scene_pairs(&sc, 1.9);
        lattice_check(&sc, "simple cubic", 1, 1, ds, As, counts, 0.0);
        scene_free(&sc);
    }
    /* FCC, d = 1 (cube a = sqrt 2): 12 rhombi d^2/(2 sqrt 2), V = d^3/sqrt 2; the six
       second neighbours at a touch the 4-valent vertices */
    {
        int m = 7, a, b, c, q;
        double A = sqrt(2.0), ds[1] = {1}, As[1] = {1 / (2 * sqrt(2.0))};
        static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
        int counts[1] = {12};
        scene_init(&sc, 3, 4 * m * m * m);
        for (a = 0, n = 0; a < m; ++a)
            for (b = 0; b < m; ++b)
                for (c = 0; c < m; ++c)
                    for (q = 0; q < 4; ++q, ++n) {
                        sc.x[n] = A * (a + basis[q][0]);
                        sc.y[n] = A * (b + basis[q][1]);
                        sc.z[n] = A * (c + basis[q][2]);
                        sc.r[n] = 0.5;
                    }
        for (c = 0; c < 3; ++c) { sc.lo[c] = -A / 4; sc.hi[c] = A * m - A / 4; }
        scene_pairs(&sc, 2.6);
        lattice_check(&sc, "FCC", 1 / sqrt(2.0), 1, ds, As, counts, 0.0);
        scene_free(&sc);
    }
    /* BCC, cube a = 1: 8 hexagons 3 sqrt(3)/16 at sqrt(3)/2, 6 squares 1/8 at 1, V = 1/2 */
    {
        int m = 9, a, b, c, q;
        double ds[2] = {sqrt(3.0) / 2, 1}, As[2] = {3 * sqrt(3.0) / 16, 1.0 / 8};
        int counts[2] = {8, 6};
        scene_init(&sc, 3, 2 * m * m * m);
        for (a = 0, n = 0; a < m; ++a)
            for (b = 0; b < m; ++b)
                for (c = 0; c < m; ++c)
                    for (q = 0; q < 2; ++q, ++n) {
                        sc.x[n] = a + 0.5 * q;
                        sc.y[n] = b + 0.5 * q;
                        sc.z[n] = c + 0.5 * q;
                        sc.r[n] = sqrt(3.0) / 4;
                    }
        for (c = 0; c < 3; ++c) { sc.lo[c] = -0.25; sc.hi[c] = m - 0.25; }
        scene_pairs(&sc, 2.2);
        lattice_check(&sc, "BCC", 0.5, 2, ds, As, counts, 0.0);
        scene_free(&sc);
    }
}

/* ======================================================================== */
/* identities, tiling, symmetry                                               */
/* ======================================================================== */

/* For every cell (cd_cells_cell): sum A n = 0, sum A n (x_f - x_i)^T = V I, each face's
   measure against the other cell's and the batch output. */
static void identities(scene *sc, const char *name, double domain, double tol_id) {
    cd_cells_face *f = xmalloc(sizeof(cd_cells_face) * 4096), *g = xmalloc(sizeof(cd_cells_face) * 4096);
    double w1 = 0, w2 = 0, wsym = 0, wbatch = 0, total = 0, wv = 0;
    int i, t, u, c, e, nf, ng, bad = 0, empties = 0;
    scene_compute(sc);
    CHECK(sc->st == CD_OK, "%s: compute: %s (where %ld)", name, cd_status_message(sc->st), sc->where);
    if (sc->st != CD_OK) return;
    for (i = 0; i < sc->n; ++i) {
        double m, S[3] = {0, 0, 0}, T[3][3], sa = 0, st = 0;
        memset(T, 0, sizeof T);
        if (scene_cell(sc, i, f, 4096, &nf, &m) != CD_OK) { ++bad; continue; }
        total += m;
        if (fabs(m - sc->o.measure[i]) > wv) wv = fabs(m - sc->o.measure[i]);
        if (m == 0) { ++empties; continue; }
        for (t = 0; t < nf; ++t) {
            double rel[3];
            for (c = 0; c < 3; ++c) rel[c] = f[t].centroid[c] - (c < sc->dim ? pos(sc, i, c) : 0);
            for (c = 0; c < sc->dim; ++c) {
                S[c] += f[t].measure * f[t].normal[c];
                for (e = 0; e < sc->dim; ++e) T[c][e] += f[t].measure * f[t].normal[c] * rel[e];
            }
            sa += f[t].measure;
            st += f[t].measure * sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]);
            if (f[t].owner >= 0) { /* the same face from the other cell */
                int k = f[t].owner, j = sc->pi[k] == i ? sc->pj[k] : sc->pi[k];
                double other = 0, mj, sc_len = pow(dist(sc, i, j), sc->dim - 1);
                if (scene_cell(sc, j, g, 4096, &ng, &mj) == CD_OK)
                    for (u = 0; u < ng; ++u)
                        if (g[u].owner == k) other = g[u].measure;
                if (fabs(other - f[t].measure) / sc_len > wsym) wsym = fabs(other - f[t].measure) / sc_len;
                if (fabs((other + f[t].measure) / 2 - sc->o.face[k]) / sc_len > wbatch)
                    wbatch = fabs((other + f[t].measure) / 2 - sc->o.face[k]) / sc_len;
            }
        }
        for (c = 0; c < sc->dim; ++c) {
            if (fabs(S[c]) / sa > w1) w1 = fabs(S[c]) / sa;
            for (e = 0; e < sc->dim; ++e) {
                double d = fabs(T[c][e] - (c == e ? m : 0)) / st;
                if (d > w2) w2 = d;
            }
        }
    }
    CHECK(bad == 0, "%s: %d cells failed in cd_cells_cell", name, bad);
    CHECK(w1 <= tol_id, "%s: |sum A n| / sum A = %.3g", name, w1);
    CHECK(w2 <= tol_id, "%s: |sum A n (x_f - x_i)^T - V I| / sum A |x_f - x_i| = %.3g", name, w2);
    CHECK(fabs(total - domain) <= 1e-13 * domain, "%s: cells tile %.17g of %.17g", name, total, domain);
    CHECK(fabs(sc->o.stats.total_measure - domain) <= 1e-13 * domain, "%s: stats total %.17g", name, sc->o.stats.total_measure);
    CHECK(wsym <= tol_id, "%s: face from i vs from j: %.3g d^(dim-1)", name, wsym);
    CHECK(wbatch <= 1e-14, "%s: batch face vs mean of cd_cells_cell: %.3g", name, wbatch);
    CHECK(wv <= 1e-14 * domain / sc->n, "%s: batch measure vs cd_cells_cell: %.3g", name, wv);
    CHECK(sc->o.stats.max_mismatch <= tol_id, "%s: stats.max_mismatch %.3g", name, sc->o.stats.max_mismatch);
    printf("  %-26s n %4d, empty %3d: sum An %.1e, sum An x^T - VI %.1e, tiling %.1e, symmetry %.1e\n", name, sc->n,
           empties, w1, w2, fabs(total - domain) / domain, wsym);
    free(f); free(g);
}

static void test_identities(void) {
    scene sc;
    /* 2D, radius ratio 1:4, non-overlapping */
    rng_state = 101;
    scene_init(&sc, 2, 400);
    sc.hi[0] = 40; sc.hi[1] = 25;
    rsa(&sc, 0.25, 1.0);
    scene_pairs(&sc, 5.0);
    identities(&sc, "2D RSA 1:4", 1000, 1e-13);
    scene_free(&sc);
    /* 2D overlapping (empty cells, centres outside their cells), corners cut by two planes */
    rng_state = 102;
    scene_init(&sc, 2, 300);
    sc.hi[0] = 20; sc.hi[1] = 20;
    poisson(&sc, 0.0, 1.5);
    sc.nplanes = 2;
    sc.planes[0] = 1; sc.planes[1] = 1; sc.planes[2] = 36;    /* x + y <= 36: corner (20, 20) cut, legs 4 */
    sc.planes[3] = -1; sc.planes[4] = 0; sc.planes[5] = -0.0; /* x >= 0 again: the same plane as the box's */
    scene_pairs(&sc, 7.0);
    identities(&sc, "2D Poisson, planes", 400 - 8, 1e-12);
    scene_free(&sc);
    /* 2D inside a 128-gon circumscribing the circle of radius 9 about (10, 10): the
       domain is the polygon, area K R^2 tan(pi/K), perimeter 2 K R tan(pi/K) */
    {
        int K = 128, q, t;
        double R = 9, per = 0, per_bad = 0, *side;
        rng_state = 105;
        scene_init(&sc, 2, 300);
        sc.hi[0] = 20; sc.hi[1] = 20;
        rsa(&sc, 0.3, 0.6);
        sc.nplanes = K;
        for (q = 0; q < K; ++q) {
            double th = 2 * TEST_PI * q / K;
            sc.planes[3 * q] = cos(th); sc.planes[3 * q + 1] = sin(th);
            sc.planes[3 * q + 2] = R + 10 * cos(th) + 10 * sin(th);
        }
        scene_pairs(&sc, 6.0);
        identities(&sc, "2D in a 128-gon", K * R * R * tan(TEST_PI / K), 1e-13);
        side = calloc((size_t)K, sizeof(double));
        for (t = 0; t < sc.o.n_bfaces && sc.st == CD_OK; ++t) {
            if (sc.o.bf_plane[t] >= 4) side[sc.o.bf_plane[t] - 4] += sc.o.bf_face[t];
            else per_bad += sc.o.bf_face[t]; /* the box is outside the polygon */
        }
        for (q = 0; q < K; ++q) {
            per += side[q];
            CHECK_REL(side[q], 2 * R * tan(TEST_PI / K), 1e-12, "128-gon: each side is covered once");
        }
        CHECK_REL(per, 2 * K * R * tan(TEST_PI / K), 1e-13, "128-gon: perimeter");
        CHECK(per_bad == 0, "128-gon: no face on the box (%g)", per_bad);
        free(side);
        scene_free(&sc);
    }
    /* 3D, radius ratio 1:2, non-overlapping */
    rng_state = 103;
    scene_init(&sc, 3, 400);
    sc.hi[0] = 10; sc.hi[1] = 8; sc.hi[2] = 8;
    rsa(&sc, 0.4, 0.8);
    scene_pairs(&sc, 4.0);
    identities(&sc, "3D RSA 1:2", 640, 1e-13);
    scene_free(&sc);
    /* 3D overlapping, a corner cut by x + y + z <= 14 (tetrahedron of legs 10 - ... ) */
    rng_state = 104;
    scene_init(&sc, 3, 300);
    sc.hi[0] = 6; sc.hi[1] = 6; sc.hi[2] = 6;
    poisson(&sc, 0.0, 1.0);
    sc.nplanes = 1;
    sc.planes[0] = 1; sc.planes[1] = 1; sc.planes[2] = 1; sc.planes[3] = 16; /* cuts the corner (6,6,6): legs 2 */
    scene_pairs(&sc, 5.0);
    identities(&sc, "3D Poisson, plane", 216 - 8.0 / 6, 1e-12);
    {   /* the boundary faces of the cut plane form its triangle, sqrt(3)/2 * 2^2 * ... */
        double tri = 0, side[6] = {0, 0, 0, 0, 0, 0};
        int t;
        for (t = 0; t < sc.o.n_bfaces && sc.st == CD_OK; ++t) {
            if (sc.o.bf_plane[t] == 6) tri += sc.o.bf_face[t];
            else side[sc.o.bf_plane[t]] += sc.o.bf_face[t];
        }
        /* the triangle x + y + z = 16 with legs 2 at the corner: equilateral, side 2 sqrt 2 */
        CHECK_REL(tri, sqrt(3.0) / 4 * 8, 1e-13, "3D: the cut plane's faces make its triangle");
        CHECK_REL(side[1], 36 - 2, 1e-13, "3D: the +x wall less the cut corner (2)");
        CHECK_REL(side[0], 36, 1e-13, "3D: the -x wall");
    }
    scene_free(&sc);
}

/* ======================================================================== */
/* brute force                                                                */
/* ======================================================================== */

/* Measures by sampling: M uniform points, each to its least power distance (all n).
   Checks every cell within 5 sigma and the rms of the z-scores. */
static void mc_cells(scene *sc, const char *name, long M) {
    long *count = xmalloc(sizeof(long) * (size_t)sc->n), s;
    double V = box_measure(sc), zmax = 0, z2 = 0;
    int i, c, nz = 0;
    memset(count, 0, sizeof(long) * (size_t)sc->n);
    for (s = 0; s < M; ++s) {
        double p[3] = {0, 0, 0}, best = HUGE_VAL;
        int arg = -1;
        for (c = 0; c < sc->dim; ++c) p[c] = sc->lo[c] + (sc->hi[c] - sc->lo[c]) * urand();
        for (i = 0; i < sc->n; ++i) {
            double q = power(sc, i, p);
            if (q < best) { best = q; arg = i; }
        }
        count[arg]++;
    }
    for (i = 0; i < sc->n; ++i) {
        double phat = (double)count[i] / (double)M, sig = V * sqrt(phat * (1 - phat) / (double)M), z;
        if (count[i] == 0) { /* no sample: the cell must be (nearly) empty */
            CHECK(sc->o.measure[i] < 20 * V / (double)M, "%s: cell %d: no sample, measure %.3g", name, i, sc->o.measure[i]);
            continue;
        }
        z = (sc->o.measure[i] - phat * V) / sig;
        if (fabs(z) > zmax) zmax = fabs(z);
        z2 += z * z;
        ++nz;
    }
    CHECK(zmax <= 5, "%s: largest |measure - sampled| = %.2f sigma", name, zmax);
    CHECK(nz > 10 && sqrt(z2 / nz) > 0.7 && sqrt(z2 / nz) < 1.3, "%s: rms z = %.3f over %d cells", name, sqrt(z2 / nz), nz);
    printf("  %-22s %ld samples: max |z| %.2f, rms z %.3f (%d cells; sigma ~ %.2g of a cell)\n", name, M, zmax,
           sqrt(z2 / nz), nz, sqrt(1.0 / (sc->n * (double)M)) * sc->n);
    free(count);
}

/* 2D faces exactly: the radical line of (i, j) cut by every other particle's half-plane
   and the box; its length against the output. */
static double exact_face2(const scene *sc, int i, int j, double *mid_t) {
    double xi[2] = {sc->x[i], sc->y[i]}, e[2] = {sc->x[j] - sc->x[i], sc->y[j] - sc->y[i]}, d, h, p0[2], t0 = -HUGE_VAL,
           t1 = HUGE_VAL, tv[2];
    int k, c;
    d = sqrt(e[0] * e[0] + e[1] * e[1]);
    e[0] /= d; e[1] /= d;
    h = (d * d + sc->r[i] * sc->r[i] - sc->r[j] * sc->r[j]) / (2 * d);
    p0[0] = xi[0] + h * e[0]; p0[1] = xi[1] + h * e[1];
    tv[0] = -e[1]; tv[1] = e[0];
    for (k = 0; k < sc->n + 4; ++k) { /* a.p <= b along p = p0 + t tv */
        double a[2], b, at, ap;
        if (k == i || k == j) continue;
        if (k < sc->n) {
            a[0] = sc->x[k] - xi[0]; a[1] = sc->y[k] - xi[1];
            /* pow_i <= pow_k: 2 a.(p - xi) <= |a|^2 + r_i^2 - r_k^2 */
            b = (a[0] * a[0] + a[1] * a[1] + sc->r[i] * sc->r[i] - sc->r[k] * sc->r[k]) / 2 + a[0] * xi[0] + a[1] * xi[1];
        } else {
            int q = k - sc->n;
            c = q / 2;
            a[0] = a[1] = 0;
            a[c] = q % 2 ? 1 : -1;
            b = q % 2 ? sc->hi[c] : -sc->lo[c];
        }
        at = a[0] * tv[0] + a[1] * tv[1];
        ap = a[0] * p0[0] + a[1] * p0[1];
        if (at > 0) { if ((b - ap) / at < t1) t1 = (b - ap) / at; }
        else if (at < 0) { if ((b - ap) / at > t0) t0 = (b - ap) / at; }
        else if (ap > b) return 0;
    }
    *mid_t = (t0 + t1) / 2;
    return t1 > t0 ? t1 - t0 : 0;
}

/* 3D faces by sampling the radical plane: points uniform in the disc of radius rho about
   the foot x_i + h e (rho from the completeness radius, which bounds the cell), kept when
   i and j have the least power distance and the point is in the box. */
static void mc_faces3(scene *sc, const char *name, int nfaces, long M) {
    double zmax = 0, z2 = 0, rmax = 0;
    int k, i, nz = 0, done = 0;
    for (i = 0; i < sc->n; ++i) if (sc->r[i] > rmax) rmax = sc->r[i];
    for (k = 0; k < sc->np && nz < nfaces; k += 3) {
        int a = sc->pi[k], b = sc->pj[k], c, q;
        double d = dist(sc, a, b), e[3], u[3], v[3], h, foot[3], R, rho, nrm, area, f, sig, z;
        long s, hit = 0;
        R = (sc->rc * sc->rc - rmax * rmax + sc->r[a] * sc->r[a]) / (2 * sc->rc);
        for (c = 0; c < 3; ++c) e[c] = (pos(sc, b, c) - pos(sc, a, c)) / d;
        h = (d * d + sc->r[a] * sc->r[a] - sc->r[b] * sc->r[b]) / (2 * d);
        if (!(R > fabs(h))) continue;
        rho = sqrt(R * R - h * h);
        for (c = 0; c < 3; ++c) foot[c] = pos(sc, a, c) + h * e[c];
        /* an orthonormal pair u, v in the plane */
        if (fabs(e[0]) < 0.9) { u[0] = 0; u[1] = e[2]; u[2] = -e[1]; }
        else { u[0] = -e[2]; u[1] = 0; u[2] = e[0]; }
        nrm = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        for (c = 0; c < 3; ++c) u[c] /= nrm;
        v[0] = e[1] * u[2] - e[2] * u[1]; v[1] = e[2] * u[0] - e[0] * u[2]; v[2] = e[0] * u[1] - e[1] * u[0];
        for (s = 0; s < M; ++s) {
            double p[3], pa, ok = 1, s1, s2;
            do { s1 = 2 * urand() - 1; s2 = 2 * urand() - 1; } while (s1 * s1 + s2 * s2 > 1);
            for (c = 0; c < 3; ++c) p[c] = foot[c] + rho * (s1 * u[c] + s2 * v[c]);
            for (c = 0; c < 3; ++c) if (p[c] < sc->lo[c] || p[c] > sc->hi[c]) ok = 0;
            if (!ok) continue;
            pa = power(sc, a, p);
            for (q = 0; q < sc->n && ok; ++q)
                if (q != a && q != b && power(sc, q, p) < pa) ok = 0;
            hit += ok != 0;
        }
        area = TEST_PI * rho * rho;
        f = (double)hit / (double)M;
        sig = area * sqrt((f > 0 ? f : 1.0 / (double)M) * (1 - f) / (double)M);
        z = (sc->o.face[k] - f * area) / sig;
        ++done;
        if (hit == 0 && sc->o.face[k] == 0) continue;
        if (fabs(z) > zmax) zmax = fabs(z);
        z2 += z * z;
        ++nz;
    }
    CHECK(zmax <= 5, "%s: largest |face - sampled| = %.2f sigma", name, zmax);
    CHECK(nz > 20 && sqrt(z2 / nz) > 0.7 && sqrt(z2 / nz) < 1.3, "%s: faces rms z = %.3f over %d", name, sqrt(z2 / nz), nz);
    printf("  %-22s %d faces (of %d pairs sampled) x %ld samples: max |z| %.2f, rms z %.3f\n", name, nz, done, M, zmax,
           sqrt(z2 / nz));
}

static void test_brute_force(void) {
    scene sc;
    int k, t, bad = 0;
    double worst = 0, bworst = 0;
    /* 2D: cells by sampling, faces exactly */
    rng_state = 201;
    scene_init(&sc, 2, 80);
    sc.hi[0] = 10; sc.hi[1] = 10;
    poisson(&sc, 0.1, 1.2); /* overlapping, ratio 1:12: empty cells possible */
    scene_pairs(&sc, HUGE_VAL);
    scene_compute(&sc);
    CHECK(sc.st == CD_OK, "2D brute force: compute %s", cd_status_message(sc.st));
    mc_cells(&sc, "2D cells (sampled)", 4000000);
    for (k = 0; k < sc.np; ++k) {
        double tm, L = exact_face2(&sc, sc.pi[k], sc.pj[k], &tm);
        if (fabs(L - sc.o.face[k]) > worst) worst = fabs(L - sc.o.face[k]);
    }
    CHECK(worst <= 1e-12, "2D faces vs the exact radical-line intersection: %.3g", worst);
    /* boundary faces exactly: the wall's segment where i has the least power distance */
    for (t = 0; t < sc.o.n_bfaces; ++t) {
        int i = sc.o.bf_particle[t], p = sc.o.bf_plane[t], c = p / 2, o2 = 1 - c, q;
        double wall = p % 2 ? sc.hi[c] : sc.lo[c], t0 = sc.lo[o2], t1 = sc.hi[o2];
        for (q = 0; q < sc.n; ++q) { /* along the wall coordinate s: pow_i(s) <= pow_q(s) is linear in s */
            double pi_[2], a, b;
            if (q == i) continue;
            pi_[0] = pos(&sc, i, o2); pi_[1] = pos(&sc, i, c);
            /* |s - xi|^2 + (w - yi)^2 - ri^2 <= |s - xq|^2 + (w - yq)^2 - rq^2 */
            a = 2 * (pos(&sc, q, o2) - pi_[0]);
            b = pos(&sc, q, o2) * pos(&sc, q, o2) - pi_[0] * pi_[0] + (wall - pos(&sc, q, c)) * (wall - pos(&sc, q, c)) -
                (wall - pi_[1]) * (wall - pi_[1]) + sc.r[i] * sc.r[i] - sc.r[q] * sc.r[q];
            if (a > 0) { if (b / a < t1) t1 = b / a; }
            else if (a < 0) { if (b / a > t0) t0 = b / a; }
            else if (b < 0) t1 = t0;
        }
        if (fabs((t1 > t0 ? t1 - t0 : 0) - sc.o.bf_face[t]) > bworst) bworst = fabs((t1 > t0 ? t1 - t0 : 0) - sc.o.bf_face[t]);
        bad += fabs(sc.o.bf_h[t] - (p % 2 ? wall - pos(&sc, i, c) : pos(&sc, i, c) - wall)) > 1e-14;
    }
    CHECK(bworst <= 1e-12, "2D boundary faces vs the exact wall segment: %.3g", bworst);
    CHECK(bad == 0, "2D boundary h: %d wrong", bad);
    printf("  2D faces exact: |dA| <= %.2g (pairs), %.2g (walls), %d empty cells\n", worst, bworst, sc.o.stats.n_empty);
    scene_free(&sc);
    /* 3D: cells and faces by sampling */
    rng_state = 202;
    scene_init(&sc, 3, 60);
    sc.hi[0] = 5; sc.hi[1] = 5; sc.hi[2] = 5;
    poisson(&sc, 0.2, 1.0);
    scene_pairs(&sc, 6.0);
    scene_compute(&sc);
    CHECK(sc.st == CD_OK, "3D brute force: compute %s", cd_status_message(sc.st));
    mc_cells(&sc, "3D cells (sampled)", 3000000);
    mc_faces3(&sc, "3D faces (sampled)", 100, 20000);
    scene_free(&sc);
}

/* ======================================================================== */
/* completeness                                                               */
/* ======================================================================== */

static int same_results(const scene *a, const scene *b, double *worst) {
    int i;
    *worst = 0;
    for (i = 0; i < a->n; ++i)
        if (fabs(a->o.measure[i] - b->o.measure[i]) > *worst) *worst = fabs(a->o.measure[i] - b->o.measure[i]);
    return *worst <= 1e-13;
}

static void test_completeness(void) {
    scene full, sc;
    int dim, fired = 0, ok_runs = 0, wrong = 0;
    /* a random set: every run that returns CD_OK equals the all-pairs cells; from
       rc_needed on, every run returns CD_OK */
    for (dim = 2; dim <= 3; ++dim) {
        double rcs[8] = {1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.5, 6.0}, need, worst;
        int q;
        rng_state = 300 + (unsigned long long)dim;
        scene_init(&full, dim, dim == 2 ? 300 : 200);
        full.hi[0] = full.hi[1] = full.hi[2] = dim == 2 ? 15 : 6;
        rsa(&full, 0.2, 0.6);
        scene_pairs(&full, HUGE_VAL);
        scene_compute(&full);
        CHECK(full.st == CD_OK, "completeness %dD: all pairs: %s", dim, cd_status_message(full.st));
        need = full.o.stats.rc_needed;
        for (q = 0; q < 9; ++q) {
            double rc = q < 8 ? rcs[q] : need * (1 + 1e-9);
            scene_init(&sc, dim, full.n);
            memcpy(sc.x, full.x, sizeof(double) * (size_t)full.n);
            memcpy(sc.y, full.y, sizeof(double) * (size_t)full.n);
            memcpy(sc.z, full.z, sizeof(double) * (size_t)full.n);
            memcpy(sc.r, full.r, sizeof(double) * (size_t)full.n);
            memcpy(sc.hi, full.hi, sizeof sc.hi);
            scene_pairs(&sc, rc);
            scene_compute(&sc);
            if (sc.st == CD_ERR_CELL_INCOMPLETE) ++fired;
            else if (sc.st == CD_OK) {
                ++ok_runs;
                wrong += !same_results(&sc, &full, &worst);
            }
            if (rc >= need) CHECK(sc.st == CD_OK, "%dD: rc %.3g >= rc_needed %.3g: %s", dim, rc, need, cd_status_message(sc.st));
            if (rc < 1.2) CHECK(sc.st == CD_ERR_CELL_INCOMPLETE && sc.where >= 0, "%dD: rc %.3g must fire (%s)", dim, rc,
                                cd_status_message(sc.st));
            scene_free(&sc);
        }
        printf("  %dD: rc_needed %.4f (all pairs)\n", dim, need);
        scene_free(&full);
    }
    CHECK(fired >= 2 && ok_runs >= 4 && wrong == 0, "random sets: %d incomplete, %d complete runs, %d wrong", fired, ok_runs, wrong);
    /* The radius term matters. Particle 0 (r = 0) inside a hexagon of point particles at
       1.6: its cell's far vertex is at 0.924, below rc/2 = 1 for rc = 2, but a large
       particle (r = 1.5) at 2.05, beyond rc and not listed, cuts it at h = 0.476: the bound
       (rc^2 - r_max^2 + r_i^2)/(2 rc) = 0.4375 refuses the cell. */
    {
        cd_cells_face f[64];
        int nf, k, st;
        double m_lie, m_true, m_ok;
        scene_init(&sc, 2, 9);
        sc.lo[0] = sc.lo[1] = -4; sc.hi[0] = sc.hi[1] = 4;
        sc.x[0] = sc.y[0] = 0;
        for (k = 0; k < 6; ++k) { sc.x[k + 1] = 1.6 * cos(k * TEST_PI / 3 + 0.5); sc.y[k + 1] = 1.6 * sin(k * TEST_PI / 3 + 0.5); }
        sc.x[7] = 2.05; sc.y[7] = 0; sc.r[7] = 1.5;
        sc.x[8] = 3.5; sc.y[8] = -3.5; /* far, never listed: keeps the list short of n - 1 */
        /* the pairs of 0 within rc = 2: the six, not the large one */
        sc.np = 6;
        sc.pi = xmalloc(sizeof(int) * 64); sc.pj = xmalloc(sizeof(int) * 64);
        for (k = 0; k < 6; ++k) { sc.pi[k] = 0; sc.pj[k] = k + 1; }
        sc.rc = 2;
        st = scene_cell(&sc, 0, f, 64, &nf, &m_ok);
        CHECK(st == CD_ERR_CELL_INCOMPLETE, "hexagon + large particle: rc = 2 must fire (%s)", cd_status_message(st));
        sc.rc = HUGE_VAL; /* the same short list with the promise "all pairs": the hexagon */
        st = scene_cell(&sc, 0, f, 64, &nf, &m_lie);
        CHECK(st == CD_OK && fabs(m_lie - 6 * 0.8 * 0.8 / sqrt(3.0)) < 1e-13, "the hexagon alone: %.15g", m_lie);
        sc.np = 7; sc.pi[6] = 0; sc.pj[6] = 7; /* the true cell */
        st = scene_cell(&sc, 0, f, 64, &nf, &m_true);
        CHECK(st == CD_OK && m_true < m_lie - 0.05, "the large particle cuts the cell: %.6g < %.6g", m_true, m_lie);
        sc.rc = 2.7; /* list within 2.7 (it contains 0-7), promise 2.7: proven, and right */
        st = scene_cell(&sc, 0, f, 64, &nf, &m_ok);
        CHECK(st == CD_OK && fabs(m_ok - m_true) < 1e-14, "rc = 2.7 proves the true cell (%s, %.15g)", cd_status_message(st), m_ok);
        sc.rc = 2.6; /* 2.686 is needed by the ball test for the far vertex at 0.924; the box
                        of the centres may prove it: then it must be the true cell */
        st = scene_cell(&sc, 0, f, 64, &nf, &m_ok);
        CHECK(st == CD_ERR_CELL_INCOMPLETE || (st == CD_OK && fabs(m_ok - m_true) < 1e-14), "rc = 2.6: %s, %.15g",
              cd_status_message(st), m_ok);
        scene_free(&sc);
    }
    /* a particle listed with every other one is proven whatever rc says */
    {
        double m;
        cd_cells_face f[16];
        int nf, st;
        scene_init(&sc, 2, 2);
        sc.x[0] = 0.2; sc.y[0] = 0.5; sc.x[1] = 0.8; sc.y[1] = 0.5;
        scene_pairs(&sc, HUGE_VAL);
        sc.rc = 1e-3;
        st = scene_cell(&sc, 0, f, 16, &nf, &m);
        CHECK(st == CD_OK && fabs(m - 0.5) < 1e-15, "two particles, rc 1e-3, pair listed: %s, %.17g", cd_status_message(st), m);
        scene_free(&sc);
    }
}

/* ======================================================================== */
/* a linear field is an exact steady state; the flux through any section      */
/* ======================================================================== */

static void steady(int dim, int axis, double ratio) {
    scene sc;
    const double Dm = 1.7, G = 0.37, c0 = 2.0;
    double *g, *kenv, *cenv, *res, *scale, plane_c[6], worst = 0, A, flux_left = 0, wflux = 0;
    int i, k, t, c, nsec;
    long where;
    rng_state = 400 + (unsigned long long)(dim * 10 + axis);
    scene_init(&sc, dim, dim == 2 ? 600 : 500);
    sc.hi[0] = dim == 2 ? 30 : 10; sc.hi[1] = dim == 2 ? 20 : 8; sc.hi[2] = 9;
    rsa(&sc, 0.5 / ratio, 0.5);
    scene_pairs(&sc, 4.5);
    if (scene_compute(&sc) != CD_OK) { CHECK(0, "steady %dD: compute %s", dim, cd_status_message(sc.st)); scene_free(&sc); return; }
    g = xmalloc(sizeof(double) * (size_t)sc.np);
    kenv = xmalloc(sizeof(double) * (size_t)sc.n);
    cenv = xmalloc(sizeof(double) * (size_t)sc.n);
    res = xmalloc(sizeof(double) * (size_t)sc.n);
    scale = xmalloc(sizeof(double) * (size_t)sc.n);
    for (c = 0; c < 6; ++c) plane_c[c] = NAN; /* sealed */
    plane_c[2 * axis] = c0 + G * sc.lo[axis];
    plane_c[2 * axis + 1] = c0 + G * sc.hi[axis];
    CHECK(cd_cells_links(&sc.s, &sc.o, Dm, g) == CD_OK, "links");
    CHECK(cd_cells_boundary(&sc.s, &sc.o, Dm, plane_c, kenv, cenv, &where) == CD_OK, "boundary");
    for (i = 0; i < sc.n; ++i) {
        double ci = c0 + G * pos(&sc, i, axis);
        res[i] = kenv[i] * (cenv[i] - ci);
        scale[i] = fabs(res[i]);
    }
    for (k = 0; k < sc.np; ++k) {
        int a = sc.pi[k], b = sc.pj[k];
        double q = g[k] * G * (pos(&sc, b, axis) - pos(&sc, a, axis));
        res[a] += q; res[b] -= q;
        scale[a] += fabs(q); scale[b] += fabs(q);
    }
    for (i = 0; i < sc.n; ++i)
        if (scale[i] > 0 && fabs(res[i]) / scale[i] > worst) worst = fabs(res[i]) / scale[i];
    A = box_measure(&sc) / (sc.hi[axis] - sc.lo[axis]);
    for (t = 0; t < sc.o.n_bfaces; ++t)
        if (sc.o.bf_plane[t] == 2 * axis) {
            int i2 = sc.o.bf_particle[t];
            flux_left += Dm * sc.o.bf_face[t] / sc.o.bf_h[t] * (c0 + G * pos(&sc, i2, axis) - plane_c[2 * axis]);
        }
    for (nsec = 1; nsec <= 3; ++nsec) { /* sections x0 = L/4, L/2, 3L/4 between centres */
        double x0 = sc.lo[axis] + nsec * (sc.hi[axis] - sc.lo[axis]) / 4, fl = 0;
        for (k = 0; k < sc.np; ++k) {
            int a = sc.pi[k], b = sc.pj[k];
            double xa = pos(&sc, a, axis), xb = pos(&sc, b, axis);
            if ((xa < x0) != (xb < x0)) fl += g[k] * G * fabs(xb - xa); /* down the gradient, from high to low x */
        }
        if (fabs(fl - Dm * G * A) / (Dm * G * A) > wflux) wflux = fabs(fl - Dm * G * A) / (Dm * G * A);
    }
    CHECK(worst <= 1e-13, "steady %dD axis %d: largest residual / flux scale %.3g", dim, axis, worst);
    CHECK(fabs(flux_left - Dm * G * A) <= 1e-13 * Dm * G * A, "steady %dD: flux through the held plane %.17g vs %.17g", dim,
          flux_left, Dm * G * A);
    CHECK(wflux <= 1e-13, "steady %dD: flux through sections off by %.3g", dim, wflux);
    printf("  %dD axis %c ratio 1:%g: residual %.1e of the flux scale; flux through the wall %.1e, sections %.1e off D_m G A\n",
           dim, "xyz"[axis], ratio, worst, fabs(flux_left - Dm * G * A) / (Dm * G * A), wflux);
    free(g); free(kenv); free(cenv); free(res); free(scale);
    scene_free(&sc);
}

static void test_steady(void) {
    steady(2, 0, 4);
    steady(2, 1, 2);
    steady(3, 0, 2);
    steady(3, 2, 4);
}

/* ======================================================================== */
/* candidate pairs                                                            */
/* ======================================================================== */

static void test_pairs(void) {
    scene sc;
    int dim;
    for (dim = 2; dim <= 3; ++dim) {
        int n = 700, i, j, k, brute = 0, bad = 0, np = -1, st, *mark;
        double rc = dim == 2 ? 1.3 : 1.1;
        size_t pb = cd_cells_pairs_work_bytes(n);
        void *pw = xmalloc(pb);
        int sent[2] = {-7, -7};
        rng_state = 500 + (unsigned long long)dim;
        scene_init(&sc, dim, n);
        sc.hi[0] = 20; sc.hi[1] = dim == 2 ? 15 : 6; sc.hi[2] = 5;
        poisson(&sc, 0, 0);
        scene_pairs(&sc, rc);
        for (i = 0; i < n; ++i)
            for (j = i + 1; j < n; ++j) brute += dist(&sc, i, j) < rc;
        mark = xmalloc(sizeof(int) * (size_t)n * (size_t)n);
        memset(mark, 0, sizeof(int) * (size_t)n * (size_t)n);
        for (k = 0; k < sc.np; ++k) {
            int a = sc.pi[k], b = sc.pj[k];
            bad += !(a < b) || !(dist(&sc, a, b) < rc) || mark[a * n + b];
            if (a >= 0 && b >= 0 && a < n && b < n) mark[a * n + b] = 1;
        }
        CHECK(sc.np == brute && bad == 0, "%dD pairs: %d found, %d by brute force, %d bad", dim, sc.np, brute, bad);
        st = cd_cells_pairs(dim, n, sc.x, sc.y, sc.z, rc, 1, sent, sent + 1, &np, pw, pb);
        CHECK(st == CD_ERR_OUTPUT_CAPACITY && np == brute && sent[0] == -7 && sent[1] == -7,
              "%dD pairs: short output refused, count %d, nothing written", dim, np);
        st = cd_cells_pairs(dim, n, sc.x, sc.y, sc.z, HUGE_VAL, 0, NULL, NULL, &np, pw, pb);
        CHECK(np == n * (n - 1) / 2, "%dD pairs: rc = HUGE_VAL counts every pair (%d)", dim, np);
        st = cd_cells_pairs(dim, n, sc.x, sc.y, sc.z, rc, 0, NULL, NULL, &np, NULL, pb);
        CHECK(st == CD_ERR_WORK_SIZE, "%dD pairs: no work block", dim);
        st = cd_cells_pairs(dim, n, sc.x, sc.y, sc.z, rc, 0, NULL, NULL, &np, pw, pb - 1);
        CHECK(st == CD_ERR_WORK_SIZE, "%dD pairs: short work block", dim);
        sc.y[5] = NAN;
        st = cd_cells_pairs(dim, n, sc.x, sc.y, sc.z, rc, 0, NULL, NULL, &np, pw, pb);
        CHECK(st == CD_ERR_NON_FINITE, "%dD pairs: NaN centre", dim);
        free(mark); free(pw);
        scene_free(&sc);
    }
}

/* ======================================================================== */
/* statuses, degenerate input                                                 */
/* ======================================================================== */

static void test_statuses(void) {
    scene sc;
    cd_cells_spec s;
    cd_cells_out o;
    double m[8], a[64], sentinel = -123.0;
    int i, st, bp[64], bq[64];
    double ba[64], bh[64];
    long where;
    void *w;
    size_t wb;
    rng_state = 600;
    scene_init(&sc, 3, 6);
    sc.hi[0] = sc.hi[1] = sc.hi[2] = 3;
    rsa(&sc, 0.3, 0.5);
    scene_pairs(&sc, HUGE_VAL);
    scene_spec(&sc);
    s = sc.s;
    o = cd_default_cells_out();
    o.measure = m; o.face = a; o.bf_cap = 64; o.bf_particle = bp; o.bf_plane = bq; o.bf_face = ba; o.bf_h = bh;
    wb = cd_cells_work_bytes(&s, &o);
    w = xmalloc(wb + 16);
#define RESET() do { for (i = 0; i < 8; ++i) m[i] = sentinel; for (i = 0; i < 64; ++i) a[i] = ba[i] = sentinel; } while (0)
#define UNTOUCHED() (m[0] == sentinel && a[0] == sentinel && ba[0] == sentinel)
    RESET();
    st = cd_cells_compute(&s, &o, w, wb, &where);
    CHECK(st == CD_OK && fabs(o.stats.total_measure - 27) < 1e-13, "6 spheres: %s", cd_status_message(st));
    RESET();
    CHECK(cd_cells_compute(&s, &o, NULL, wb, &where) == CD_ERR_WORK_SIZE && UNTOUCHED(), "no work block");
    CHECK(cd_cells_compute(&s, &o, w, wb - 1, &where) == CD_ERR_WORK_SIZE && UNTOUCHED(), "short work block");
    CHECK(cd_cells_compute(&s, &o, (char *)w + 4, wb, &where) == CD_ERR_INVALID_ARGUMENT && UNTOUCHED(), "misaligned block");
    o.bf_cap = 2;
    CHECK(cd_cells_compute(&s, &o, w, wb, &where) == CD_ERR_OUTPUT_CAPACITY && o.n_bfaces > 2 && UNTOUCHED(),
          "boundary faces: capacity 2 refused, %d needed, nothing written", o.n_bfaces);
    o.bf_cap = 64;
    CHECK(cd_cells_work_bytes(NULL, &o) == 0, "work bytes of NULL spec");
    { cd_cells_spec t = s; t.n = -1; CHECK(cd_cells_work_bytes(&t, &o) == 0, "work bytes of n < 0"); }
#define EXPECT(expr_mod, status, want_where, text) do { cd_cells_spec t = s; double xs[6], ys[6], zs[6], rs[6]; int ps[64], qs[64]; \
        memcpy(xs, sc.x, sizeof xs); memcpy(ys, sc.y, sizeof ys); memcpy(zs, sc.z, sizeof zs); memcpy(rs, sc.r, sizeof rs); \
        memcpy(ps, sc.pi, sizeof(int) * (size_t)sc.np); memcpy(qs, sc.pj, sizeof(int) * (size_t)sc.np); \
        t.x = xs; t.y = ys; t.z = zs; t.r = rs; t.pi = ps; t.pj = qs; expr_mod; RESET(); \
        st = cd_cells_compute(&t, &o, w, wb, &where); \
        CHECK(st == (status) && (want_where < -1 || where == want_where) && UNTOUCHED(), "%s: %s, where %ld", text, cd_status_message(st), where); } while (0)
    EXPECT(xs[3] = NAN, CD_ERR_NON_FINITE, 3, "NaN x");
    EXPECT(zs[2] = HUGE_VAL, CD_ERR_NON_FINITE, 2, "infinite z");
    EXPECT(rs[4] = NAN, CD_ERR_NON_FINITE, 4, "NaN radius");
    EXPECT(rs[1] = -0.1, CD_ERR_NEGATIVE_RADIUS, 1, "negative radius");
    EXPECT(qs[2] = 6, CD_ERR_INDEX_RANGE, 2, "pair index n");
    EXPECT(ps[3] = -1, CD_ERR_INDEX_RANGE, 3, "pair index -1");
    EXPECT(qs[4] = ps[4], CD_ERR_SELF_LINK, 4, "self pair");
    EXPECT((ps[1] = qs[0], qs[1] = ps[0]), CD_ERR_DUPLICATE_LINK, -2, "the same pair twice, reversed");
    EXPECT(t.rc = 0, CD_ERR_INVALID_ARGUMENT, -1, "rc = 0");
    EXPECT(t.rc = NAN, CD_ERR_INVALID_ARGUMENT, -1, "rc = NaN");
    EXPECT(t.dim = 4, CD_ERR_INVALID_ARGUMENT, -1, "dim 4");
    EXPECT(t.tol = -1, CD_ERR_INVALID_ARGUMENT, -1, "negative tol");
    EXPECT(t.hi[1] = t.lo[1], CD_ERR_BAD_BOUNDARY, 2, "empty box in y");
    EXPECT(t.lo[2] = NAN, CD_ERR_BAD_BOUNDARY, 4, "NaN box");
    {
        double pl[8] = {0, 0, 0, 1, 1, 0, 0, NAN};
        EXPECT((t.nplanes = 1, t.planes = pl), CD_ERR_BAD_BOUNDARY, 6, "zero normal");
        EXPECT((t.nplanes = 1, t.planes = pl + 4), CD_ERR_BAD_BOUNDARY, 6, "NaN offset");
        EXPECT((t.nplanes = 1, t.planes = NULL), CD_ERR_INVALID_ARGUMENT, -1, "planes NULL");
    }
    EXPECT(t.max_vertices = 7, CD_ERR_CELL_CAPACITY, 0, "7 vertices cannot hold the start box");
    EXPECT(t.max_vertices = 9, CD_ERR_CELL_CAPACITY, -2, "9 vertices for cells with more");
    EXPECT((xs[5] = xs[2], ys[5] = ys[2], zs[5] = zs[2], rs[5] = rs[2]), CD_ERR_COINCIDENT, -2, "coincident, equal radii");
    /* NULL outputs */
    { cd_cells_out t = o; t.measure = NULL; CHECK(cd_cells_compute(&s, &t, w, wb, &where) == CD_ERR_INVALID_ARGUMENT, "NULL measure"); }
    { cd_cells_out t = o; t.face = NULL; CHECK(cd_cells_compute(&s, &t, w, wb, &where) == CD_ERR_INVALID_ARGUMENT, "NULL face"); }
    CHECK(cd_cells_compute(NULL, &o, w, wb, &where) == CD_ERR_INVALID_ARGUMENT, "NULL spec");
    CHECK(cd_cells_compute(&s, NULL, w, wb, &where) == CD_ERR_INVALID_ARGUMENT, "NULL out");
    /* zero particles, one particle */
    {
        cd_cells_spec t = cd_default_cells_spec();
        cd_cells_out u = cd_default_cells_out();
        double one[1] = {0.3}, yy[1] = {0.6}, mm[1] = {-1}, fa[8], fh[8];
        int fp[8], fq[8];
        size_t b0;
        void *w0;
        b0 = cd_cells_work_bytes(&t, &u);
        w0 = xmalloc(b0);
        CHECK(b0 > 0 && cd_cells_compute(&t, &u, w0, b0, &where) == CD_OK && u.n_bfaces == 0, "zero particles");
        free(w0);
        t.n = 1; t.x = one; t.y = yy; t.lo[0] = 0; t.hi[0] = 2; t.rc = 0.01;
        u.measure = mm; u.bf_cap = 8; u.bf_particle = fp; u.bf_plane = fq; u.bf_face = fa; u.bf_h = fh;
        b0 = cd_cells_work_bytes(&t, &u);
        w0 = xmalloc(b0);
        st = cd_cells_compute(&t, &u, w0, b0, &where);
        CHECK(st == CD_OK && mm[0] == 2 && u.n_bfaces == 4, "one disk: the whole box (%s, %g, %d faces)", cd_status_message(st), mm[0],
              u.n_bfaces);
        if (st == CD_OK)
            for (i = 0; i < 4; ++i) {
                double want_a = fq[i] < 2 ? 1 : 2, want_h = fq[i] == 0 ? 0.3 : fq[i] == 1 ? 1.7 : fq[i] == 2 ? 0.6 : 0.4;
                CHECK(fabs(fa[i] - want_a) < 1e-15 && fabs(fh[i] - want_h) < 1e-15, "one disk: wall %d: %g, h %g", fq[i], fa[i], fh[i]);
            }
        free(w0);
    }
    free(w);
    scene_free(&sc);
#undef EXPECT
#undef RESET
#undef UNTOUCHED
}

/* Runs f in a child with an alarm of the given seconds: 1 when it returned. */
static int returns_within(void (*f)(void), unsigned seconds) {
    int status = 0;
    pid_t pid;
    fflush(stdout);
    pid = fork();
    if (pid < 0) return 0;
    if (pid == 0) {
        alarm(seconds);
        f();
        _exit(0);
    }
    if (waitpid(pid, &status, 0) != pid) return 0;
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

/* The box [0, 1e-200]^2: its volume underflows to 0, and the grid of the visit
   order, w = sqrt(0 / n) = 0 growing by w *= 1.25, never ended. */
static void tiny_box_run(void) {
    double x[1] = {0}, y[1] = {0}, meas[1];
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    size_t wb;
    void *w;
    long where;
    s.dim = 2; s.n = 1; s.x = x; s.y = y; s.hi[0] = 1e-200; s.hi[1] = 1e-200;
    o.measure = meas;
    wb = cd_cells_work_bytes(&s, &o);
    w = xmalloc(wb);
    (void)cd_cells_compute(&s, &o, w, wb, &where);
    free(w);
}

/* cd_cells_pairs with rc = 1e-323: the cell width, a denormal, did not grow by
   cell *= 1.25, and the widening never ended. */
static void tiny_rc_run(void) {
    double x[2] = {0, 1}, y[2] = {0, 1};
    int pi[1], pj[1], np = -1, st;
    size_t wb = cd_cells_pairs_work_bytes(2);
    void *w = xmalloc(wb);
    st = cd_cells_pairs(2, 2, x, y, NULL, 1e-323, 1, pi, pj, &np, w, wb);
    free(w);
    if (st != CD_OK || np != 0) _exit(3);
}

/* Boxes and values at the ends of double: the calls return, and return CD_OK only
   with finite outputs (else CD_ERR_NON_FINITE with nothing written). Each case
   failed before: a hang (the tiny box, the tiny rc), cd_cells_cell's CD_OK with an
   infinite measure where cd_cells_compute refused the same cell, cd_cells_compute's
   CD_OK with infinite boundary faces of a finite box (|S|^2 of a face of 2.4e292
   overflows), cd_cells_boundary's c_env = -inf from k_b plane_c = 2 (-DBL_MAX). */
static void test_extreme_boxes(void) {
    long where;
    CHECK(returns_within(tiny_box_run, 10), "cd_cells_compute on the box [0, 1e-200]^2 returns");
    CHECK(returns_within(tiny_rc_run, 10), "cd_cells_pairs with rc = 1e-323 returns, CD_OK, no pair");
    { /* distances whose square overflows or underflows: d^2 < rc^2 missed them */
        static const struct { double d, rc; int pairs; } cases[] = {
            {1e160, HUGE_VAL, 1}, {1e160, 1e200, 1}, {1e160, 1e159, 0}, {1e-200, 1e-190, 1},
            {1e-200, 1e-210, 0}, {1e-170, 2e-170, 1}, {1.7e308, HUGE_VAL, 1}};
        int k;
        for (k = 0; k < (int)(sizeof cases / sizeof cases[0]); ++k) {
            double x[2] = {0, 0}, y[2] = {0, 0};
            int pi[1], pj[1], np = -1, st;
            size_t wb = cd_cells_pairs_work_bytes(2);
            void *w = xmalloc(wb);
            x[1] = cases[k].d * 0.6; y[1] = cases[k].d * 0.8;
            if (cases[k].d > 1e308) { x[0] = -0.85e308; x[1] = 0.85e308; y[1] = 0; }
            st = cd_cells_pairs(2, 2, x, y, NULL, cases[k].rc, 1, pi, pj, &np, w, wb);
            CHECK(st == CD_OK && np == cases[k].pairs, "cd_cells_pairs: centres %g apart, rc %g: %s, %d pairs",
                  cases[k].d, cases[k].rc, cd_status_message(st), np);
            free(w);
        }
    }
    { /* the box [0, 1e200]^2: the cell's measure is 1e400 */
        double x[1] = {1}, y[1] = {1}, meas[1] = {-1}, measure = -1, bff[4], bfh[4];
        int bfp[4], bfl[4], nf = -1, st1, st2;
        cd_cells_spec s = cd_default_cells_spec();
        cd_cells_out o = cd_default_cells_out();
        cd_cells_face faces[8];
        size_t wb;
        void *w;
        s.dim = 2; s.n = 1; s.x = x; s.y = y; s.hi[0] = 1e200; s.hi[1] = 1e200;
        o.measure = meas;
        o.bf_cap = 4; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
        wb = cd_cells_work_bytes(&s, &o);
        w = xmalloc(wb);
        st1 = cd_cells_compute(&s, &o, w, wb, &where);
        CHECK(st1 == CD_ERR_NON_FINITE && meas[0] == -1, "box 1e200^2: cd_cells_compute %s", cd_status_message(st1));
        st2 = cd_cells_cell(&s, 0, faces, 8, &nf, &measure, w, wb, &where);
        CHECK(st2 == CD_ERR_NON_FINITE && where == 0 && nf == -1 && measure == -1,
              "box 1e200^2: cd_cells_cell as cd_cells_compute: %s, where %ld, measure %g", cd_status_message(st2), where,
              measure);
        s.hi[0] = s.hi[1] = 1e150; /* 1e300: finite */
        st2 = cd_cells_cell(&s, 0, faces, 8, &nf, &measure, w, wb, &where);
        CHECK(st2 == CD_OK && measure == 1e150 * 1e150 && nf == 4, "box 1e150^2: %s, measure %g",
              cd_status_message(st2), measure);
        free(w);
    }
    { /* 3D: 5.4 x 4.4e291 x 5.4, one sphere: the two large faces are 2.4e292 */
        double x[1] = {2.6144405997693192}, y[1] = {2.6144405997693192}, z[1] = {4.6936543113468776};
        double r[1] = {1.4105328719723182}, meas[1] = {-1}, bff[6], bfh[6];
        int bfp[6], bfl[6], st, k, finite = 1;
        cd_cells_spec s = cd_default_cells_spec();
        cd_cells_out o = cd_default_cells_out();
        size_t wb;
        void *w;
        s.dim = 3; s.n = 1; s.x = x; s.y = y; s.z = z; s.r = r;
        s.hi[0] = 5.37647; s.hi[1] = 4.44172e291; s.hi[2] = 5.37647;
        o.measure = meas;
        o.bf_cap = 6; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
        for (k = 0; k < 6; ++k) bff[k] = -1;
        wb = cd_cells_work_bytes(&s, &o);
        w = xmalloc(wb);
        st = cd_cells_compute(&s, &o, w, wb, &where);
        for (k = 0; st == CD_OK && k < o.n_bfaces; ++k) finite = finite && isfinite(bff[k]) && isfinite(bfh[k]);
        CHECK((st == CD_OK && finite) || (st == CD_ERR_NON_FINITE && meas[0] == -1 && bff[0] == -1),
              "box 5.4 x 4.4e291 x 5.4: %s, boundary face 0: %g (exact %g)", cd_status_message(st), bff[0],
              4.44172e291 * 5.37647);
        free(w);
    }
    { /* held values near DBL_MAX: c_env is their conductance-weighted mean */
        double x[1] = {0.5}, y[1] = {0.5}, meas[1], bff[4], bfh[4], ke[1] = {-1}, ce[1] = {-1};
        double plane_c[4] = {-DBL_MAX, -DBL_MAX, 0, 0};
        int bfp[4], bfl[4], st;
        cd_cells_spec s = cd_default_cells_spec();
        cd_cells_out o = cd_default_cells_out();
        size_t wb;
        void *w;
        s.dim = 2; s.n = 1; s.x = x; s.y = y;
        o.measure = meas;
        o.bf_cap = 4; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
        wb = cd_cells_work_bytes(&s, &o);
        w = xmalloc(wb);
        st = cd_cells_compute(&s, &o, w, wb, &where);
        /* four faces of 1 at h = 1/2: k_b = 2 each, c_env = (2 + 2) (-DBL_MAX) / 8 */
        if (st == CD_OK) st = cd_cells_boundary(&s, &o, 1.0, plane_c, ke, ce, &where);
        CHECK(st == CD_OK && ke[0] == 8 && ce[0] == -DBL_MAX / 2, "plane_c = -DBL_MAX on two faces: %s, k_env %g, c_env %g",
              cd_status_message(st), ke[0], ce[0]);
        { /* a large conductance times an ordinary value: k_b = 2e300, k_b 1e12 overflows */
            double pc[4] = {1e12, 0.75, 0.49, 0.79}, ref = (1e12 + 0.75 + 0.49 + 0.79) / 4;
            st = cd_cells_boundary(&s, &o, 1e300, pc, ke, ce, &where);
            CHECK(st == CD_OK && fabs(ke[0] - 8e300) <= 1e-15 * 8e300 && fabs(ce[0] - ref) <= 1e-15 * ref,
                  "D_m = 1e300, plane_c up to 1e12: %s, k_env %g, c_env %.17g (mean %.17g)", cd_status_message(st), ke[0],
                  ce[0], ref);
        }
        ke[0] = ce[0] = -1;
        st = cd_cells_boundary(&s, &o, 0.6e308, plane_c, ke, ce, &where); /* k_b = 1.2e308, their sum overflows */
        CHECK(st == CD_ERR_NON_FINITE && ke[0] == -1 && ce[0] == -1, "D_m = 6e307: the sum of k_b: %s, nothing written",
              cd_status_message(st));
        free(w);
    }
}

static void test_degenerate(void) {
    scene sc;
    int i, st;
    /* coincident centres, unequal radii: the smaller cell is empty and the others are as
       without it */
    {
        double m_without[5];
        rng_state = 700;
        scene_init(&sc, 2, 5);
        sc.hi[0] = sc.hi[1] = 4;
        rsa(&sc, 0.3, 0.6);
        scene_pairs(&sc, HUGE_VAL);
        scene_compute(&sc);
        for (i = 0; i < 5; ++i) m_without[i] = sc.o.measure[i];
        scene_free(&sc);
        rng_state = 700;
        scene_init(&sc, 2, 6);
        sc.hi[0] = sc.hi[1] = 4;
        sc.n = 5;
        rsa(&sc, 0.3, 0.6);
        sc.n = 6;
        sc.x[5] = sc.x[2]; sc.y[5] = sc.y[2]; sc.r[5] = sc.r[2] * 0.5;
        scene_pairs(&sc, HUGE_VAL);
        st = scene_compute(&sc);
        CHECK(st == CD_OK && sc.o.measure[5] == 0 && sc.o.stats.n_empty == 1, "coincident, smaller radius: empty (%s, %g)",
              cd_status_message(st), sc.o.measure[5]);
        for (i = 0; i < 5 && st == CD_OK; ++i)
            CHECK(fabs(sc.o.measure[i] - m_without[i]) < 1e-14, "coincident: cell %d as without it", i);
        scene_free(&sc);
    }
    /* a small particle swallowed by two large overlapping ones: empty cell, zero faces */
    {
        scene_init(&sc, 3, 3);
        sc.hi[0] = 4; sc.hi[1] = sc.hi[2] = 2;
        sc.x[0] = 1.5; sc.y[0] = 1; sc.z[0] = 1; sc.r[0] = 1;
        sc.x[1] = 2.5; sc.y[1] = 1; sc.z[1] = 1; sc.r[1] = 1;
        sc.x[2] = 2.0; sc.y[2] = 1.1; sc.z[2] = 1; sc.r[2] = 0.1;
        scene_pairs(&sc, HUGE_VAL);
        st = scene_compute(&sc);
        CHECK(st == CD_OK && sc.o.measure[2] == 0 && sc.o.measure[0] == 8 && sc.o.measure[1] == 8,
              "swallowed sphere: %s, measures %g %g %g", cd_status_message(st), sc.o.measure[0], sc.o.measure[1], sc.o.measure[2]);
        scene_free(&sc);
    }
    /* collinear centres: the cells are slabs */
    {
        int n = 9, k;
        double worst = 0;
        scene_init(&sc, 2, n);
        sc.hi[0] = n; sc.hi[1] = 1;
        for (i = 0; i < n; ++i) { sc.x[i] = i + 0.5; sc.y[i] = 0.5; sc.r[i] = 0.5; }
        scene_pairs(&sc, HUGE_VAL);
        st = scene_compute(&sc);
        for (i = 0; i < n && st == CD_OK; ++i) if (fabs(sc.o.measure[i] - 1) > worst) worst = fabs(sc.o.measure[i] - 1);
        for (k = 0; k < sc.np && st == CD_OK; ++k)
            worst += fabs(sc.o.face[k] - (sc.pj[k] - sc.pi[k] == 1 ? 1.0 : 0.0));
        CHECK(st == CD_OK && worst < 1e-14, "collinear disks: unit slabs, faces 1 or 0 (%s, %.3g)", cd_status_message(st), worst);
        scene_free(&sc);
    }
    /* lattice sites with holes, and sites drawn with replacement (coincident centres
       with distinct radii), radii from a few values: many exactly co-circular and
       co-spherical vertices; every set must tile its box */
    {
        int trial, bad = 0, fails = 0;
        rng_state = 710;
        for (trial = 0; trial < 80; ++trial) {
            int dim = 2 + trial % 2, m = dim == 2 ? 10 : 5, c;
            scene_init(&sc, dim, 150);
            for (c = 0; c < 3; ++c) sc.hi[c] = m;
            for (i = 0; i < sc.n; ++i) {
                sc.x[i] = (int)(urand() * m) + 0.5;
                sc.y[i] = (int)(urand() * m) + 0.5;
                sc.z[i] = dim == 3 ? (int)(urand() * m) + 0.5 : 0;
                sc.r[i] = trial % 4 < 2 ? 0.3 * (int)(urand() * 3) + 0.001 * i : 0.25 * (int)(urand() * 3);
            }
            if (trial % 4 >= 2) { /* no coincident centres: keep the first of each site */
                int k2 = 0, q;
                for (i = 0; i < sc.n; ++i) {
                    int dup = 0;
                    for (q = 0; q < k2 && !dup; ++q) dup = sc.x[q] == sc.x[i] && sc.y[q] == sc.y[i] && sc.z[q] == sc.z[i];
                    if (!dup) { sc.x[k2] = sc.x[i]; sc.y[k2] = sc.y[i]; sc.z[k2] = sc.z[i]; sc.r[k2] = sc.r[i]; ++k2; }
                }
                sc.n = k2;
            }
            scene_pairs(&sc, HUGE_VAL);
            if (scene_compute(&sc) != CD_OK) ++fails;
            else bad += fabs(sc.o.stats.total_measure - box_measure(&sc)) > 1e-12 * box_measure(&sc) ||
                        sc.o.stats.max_mismatch > 1e-12;
            scene_free(&sc);
        }
        CHECK(fails == 0 && bad == 0, "degenerate lattice sets: %d failed, %d off (of 80)", fails, bad);
    }
    /* four disks meeting at a point, rotated: the diagonal pair touches at a vertex */
    {
        double th = 0.3, cth = cos(th), sth = sin(th), pts[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
        int k, diag_bad = 0;
        scene_init(&sc, 2, 4);
        sc.lo[0] = sc.lo[1] = -3; sc.hi[0] = sc.hi[1] = 3;
        for (i = 0; i < 4; ++i) {
            sc.x[i] = cth * pts[i][0] - sth * pts[i][1];
            sc.y[i] = sth * pts[i][0] + cth * pts[i][1];
            sc.r[i] = 0.7;
        }
        scene_pairs(&sc, HUGE_VAL);
        st = scene_compute(&sc);
        for (k = 0; k < sc.np && st == CD_OK; ++k)
            if ((sc.pi[k] + sc.pj[k]) % 2 == 0) diag_bad += sc.o.face[k] != 0;
        CHECK(st == CD_OK && diag_bad == 0 && fabs(sc.o.measure[0] - 9) < 1e-13, "four disks at a vertex: %s, %d diagonal faces",
              cd_status_message(st), diag_bad);
        scene_free(&sc);
    }
}

/* the opening and boundary conductances, and their refusals */
static void test_conductances(void) {
    scene sc;
    double ki = -1, kj = -1, g[16] = {0}, kenv[4], cenv[4], pc[4] = {1, NAN, NAN, NAN};
    long where;
    int st;
    scene_init(&sc, 2, 3);
    sc.hi[0] = 3; sc.hi[1] = 1;
    sc.x[0] = 0.5; sc.y[0] = 0.5; sc.r[0] = 0.5;
    sc.x[1] = 1.5; sc.y[1] = 0.5; sc.r[1] = 0.5;
    sc.x[2] = 2.5; sc.y[2] = 0.5; sc.r[2] = 0.2;
    scene_pairs(&sc, HUGE_VAL);
    scene_compute(&sc);
    /* pair 0 is (0, 1): face 1 at h 0.5 each; pair (1, 2): h_1 = (1 + 0.25 - 0.04)/2 = 0.605 */
    st = cd_cells_opening(&sc.s, &sc.o, 0, 2.0, &ki, &kj);
    CHECK(st == CD_OK && fabs(ki - 4) < 1e-15 && fabs(kj - 4) < 1e-15, "opening (0,1): %g %g", ki, kj);
    st = cd_cells_opening(&sc.s, &sc.o, 2, 2.0, &ki, &kj);
    CHECK(st == CD_OK && fabs(ki - 2 / 0.605) < 1e-14 && fabs(kj - 2 / 0.395) < 1e-14, "opening (1,2): %g %g", ki, kj);
    st = cd_cells_opening(&sc.s, &sc.o, 1, 2.0, &ki, &kj);
    CHECK(st == CD_OK && ki == 0 && kj == 0, "opening a zero face (0,2): 0");
    st = cd_cells_links(&sc.s, &sc.o, 2.0, g);
    CHECK(st == CD_OK && fabs(g[0] - 2) < 1e-15 && g[1] == 0 && fabs(g[2] - 2) < 1e-15, "links: %g %g %g", g[0], g[1], g[2]);
    st = cd_cells_boundary(&sc.s, &sc.o, 2.0, pc, kenv, cenv, &where);
    CHECK(st == CD_OK && fabs(kenv[0] - 4) < 1e-15 && cenv[0] == 1 && kenv[1] == 0 && kenv[2] == 0, "boundary: %g %g", kenv[0], cenv[0]);
    CHECK(cd_cells_links(&sc.s, &sc.o, -1, g) == CD_ERR_INVALID_ARGUMENT, "links: negative D_m");
    CHECK(cd_cells_opening(&sc.s, &sc.o, 5, 1, &ki, &kj) == CD_ERR_INVALID_ARGUMENT, "opening: pair out of range");
    scene_free(&sc);
    /* a centre behind its face: overlapping disks (h_i < 0), and a centre outside the box */
    scene_init(&sc, 2, 2);
    sc.lo[0] = -1; sc.hi[0] = 3; sc.hi[1] = 1;
    sc.x[0] = 0.9; sc.y[0] = 0.5; sc.r[0] = 0.1;
    sc.x[1] = 1.1; sc.y[1] = 0.5; sc.r[1] = 0.3; /* h_0 = (0.04 + 0.01 - 0.09)/0.4 = -0.1 */
    scene_pairs(&sc, HUGE_VAL);
    st = scene_compute(&sc);
    CHECK(st == CD_OK && sc.o.h_i[0] < 0 && sc.o.face[0] > 0, "overlap: h_i %g < 0", sc.o.h_i[0]);
    st = cd_cells_opening(&sc.s, &sc.o, 0, 1, &ki, &kj);
    CHECK(st == CD_ERR_FACE_BEHIND, "opening a face behind its centre: %s", cd_status_message(st));
    scene_free(&sc);
    scene_init(&sc, 2, 2);
    sc.hi[0] = 2; sc.hi[1] = 1;
    sc.x[0] = -0.1; sc.y[0] = 0.5; sc.r[0] = 0.5; /* centre outside the box: its h to x = 0 is -0.1 */
    sc.x[1] = 1.5; sc.y[1] = 0.5; sc.r[1] = 0.5;
    scene_pairs(&sc, HUGE_VAL);
    st = scene_compute(&sc);
    kenv[0] = -5;
    CHECK(st == CD_OK, "centre outside the box: %s", cd_status_message(st));
    st = cd_cells_boundary(&sc.s, &sc.o, 1.0, pc, kenv, cenv, &where);
    CHECK(st == CD_ERR_FACE_BEHIND && where >= 0 && kenv[0] == -5, "held face behind its centre: %s, where %ld, nothing written",
          cd_status_message(st), where);
    scene_free(&sc);
}

/* ======================================================================== */
/* Crank's sphere                                                             */
/* ======================================================================== */

/* u = r c: u_t = u_rr on (0, 1), u(0) = u(1) = 0, u(r, 0) = r; nodes r_i = i h.
   M_t/M_inf = 1 - 3 int_0^1 c r^2 dr = 1 - 3 int u r dr (trapezoid: u r = 0 at both ends). */
typedef struct mol_grid { int m; double h; } mol_grid;

static int mol_rhs(double t, const double y[], double f[], void *params) {
    const mol_grid *g = params;
    int i, m = g->m;
    double ih2 = 1 / (g->h * g->h);
    (void)t;
    for (i = 0; i < m - 1; ++i) { /* unknowns u_1 .. u_{m-1} */
        double lo = i > 0 ? y[i - 1] : 0, hi = i + 1 < m - 1 ? y[i + 1] : 0;
        f[i] = (lo - 2 * y[i] + hi) * ih2;
    }
    return GSL_SUCCESS;
}

static int mol_jac(double t, const double y[], double *dfdy, double dfdt[], void *params) {
    const mol_grid *g = params;
    int i, m = g->m - 1;
    double ih2 = 1 / (g->h * g->h);
    (void)t; (void)y;
    memset(dfdy, 0, sizeof(double) * (size_t)m * (size_t)m);
    for (i = 0; i < m; ++i) {
        dfdy[i * m + i] = -2 * ih2;
        if (i > 0) dfdy[i * m + i - 1] = ih2;
        if (i + 1 < m) dfdy[i * m + i + 1] = ih2;
        dfdt[i] = 0;
    }
    return GSL_SUCCESS;
}

#define SPH_NTAU 5
#define SPH_NRHO 4
static const double sph_taus[SPH_NTAU] = {0.01, 0.03, 0.05, 0.1, 0.3};
static const double sph_rhos[SPH_NRHO] = {0.2, 0.4, 0.6, 0.8};

static int mol_solve(int m, double loss[SPH_NTAU], double prof[SPH_NTAU][SPH_NRHO]) {
    mol_grid g;
    gsl_odeiv2_system sys;
    gsl_odeiv2_driver *d;
    double *y = xmalloc(sizeof(double) * (size_t)m), t = 0;
    int i, k, st = GSL_SUCCESS;
    g.m = m;
    g.h = 1.0 / m;
    for (i = 0; i < m - 1; ++i) y[i] = (i + 1) * g.h;
    sys.function = mol_rhs; sys.jacobian = mol_jac; sys.dimension = (size_t)(m - 1); sys.params = &g;
    d = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_msbdf, 1e-10, 1e-12, 1e-12);
    for (k = 0; k < SPH_NTAU && st == GSL_SUCCESS; ++k) {
        double s = 0;
        st = gsl_odeiv2_driver_apply(d, &t, sph_taus[k], y);
        for (i = 0; i < m - 1; ++i) s += y[i] * (i + 1) * g.h;
        loss[k] = 1 - 3 * g.h * s;
        for (i = 0; i < SPH_NRHO; ++i) {
            int node = (int)(sph_rhos[i] * m + 0.5);
            prof[k][i] = y[node - 1] / (node * g.h);
        }
    }
    gsl_odeiv2_driver_free(d);
    free(y);
    return st;
}

static double richardson(const double v[4], double *change) {
    double r1[3], r2[2], r3;
    int i;
    for (i = 0; i < 3; ++i) r1[i] = (4 * v[i + 1] - v[i]) / 3;
    for (i = 0; i < 2; ++i) r2[i] = (16 * r1[i + 1] - r1[i]) / 15;
    r3 = (64 * r2[1] - r2[0]) / 63;
    *change = fabs(r3 - r2[1]);
    return r3;
}

/* the long series in long double with every term that matters */
static long double ref_sum(double tau, int from) {
    long double s = 0, pi = 3.14159265358979323846264338327950288L;
    int n;
    for (n = 200000; n > from; --n) {
        long double e = (long double)n * n * pi * pi * tau;
        if (e < 11000) s += expl(-e) / ((long double)n * n);
    }
    return s * 6 / (pi * pi);
}

static double loss_root_f(double tau, void *p) { (void)p; return cd_sphere_loss_terms(tau, 40) - 0.5; }

static void test_sphere(void) {
    int i, k, N, bad = 0;
    double worst = 0, tw = 0, ratio_max = 0;
    /* the two series against each other */
    for (i = 0; i <= 40; ++i) {
        double tau = pow(10, -4 + 3.7 * i / 40), a = cd_sphere_loss_terms(tau, 3000), b = cd_sphere_loss_short(tau, 60);
        if (fabs(a - b) > worst) worst = fabs(a - b);
    }
    CHECK(worst <= 3e-15, "6.20 (3000 terms) vs 6.21 (60 terms) on [1e-4, 0.5]: %.3g", worst);
    printf("  long vs short series on [1e-4, 0.5]: %.2g\n", worst);
    /* tail bounds: above the omitted sum, and not far above */
    for (i = 0; i < 6; ++i)
        for (N = 0; N <= 60; N += (N < 5 ? 1 : 11)) {
            double taus[6] = {1e-6, 1e-4, 1e-3, 0.01, 0.1, 1.0}, tau = taus[i];
            double om = (double)ref_sum(tau, N), bd = cd_sphere_loss_tail(tau, N), sm = 0, sb, x;
            int n;
            if (bd < om * (1 - 1e-12)) ++bad;
            if (om > 1e-300 && bd / om > ratio_max) ratio_max = bd / om;
            /* short series: the omitted image terms 12 sqrt(tau) sum_{n > N} ierfc(n / sqrt tau) */
            for (n = N + 200; n > N; --n) {
                x = n / sqrt(tau);
                sm += exp(-x * x) / sqrt(TEST_PI) - x * erfc(x);
            }
            sm *= 12 * sqrt(tau);
            sb = cd_sphere_loss_short_tail(tau, N);
            if (sb < sm * (1 - 1e-9)) ++bad;
            if (sm > 1e-290 && sb / sm > tw) tw = sb / sm;
        }
    CHECK(bad == 0, "tail bounds below the omitted sums: %d", bad);
    CHECK(ratio_max < 4, "6.20 tail bound / omitted <= %.3g", ratio_max);
    CHECK(tw < 2.5, "6.21 tail bound / omitted <= %.3g", tw);
    printf("  tail bounds: 6.20 at most %.3g x the omitted sum, 6.21 at most %.3g x\n", ratio_max, tw);
    /* cd_sphere_loss within tol */
    worst = 0;
    bad = 0;
    for (i = 0; i <= 60; ++i) {
        double tau = pow(10, -8 + 9 * i / 60.0), ref = (double)(1 - ref_sum(tau, 0)), tols[3] = {1e-6, 1e-10, 1e-14};
        for (k = 0; k < 3; ++k) {
            double d = fabs(cd_sphere_loss(tau, tols[k]) - ref);
            if (d > tols[k] + 4e-16) ++bad;
            if (k == 2 && d > worst) worst = d;
        }
    }
    CHECK(bad == 0, "cd_sphere_loss within tol on [1e-8, 10]: %d misses", bad);
    printf("  cd_sphere_loss(tau, 1e-14) vs long-double 6.20: %.2g\n", worst);
    /* the half time by GSL's Brent */
    {
        gsl_root_fsolver *rs = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
        gsl_function F;
        double root = 0, h = cd_sphere_half_tau();
        int it, st;
        F.function = loss_root_f;
        F.params = NULL;
        gsl_root_fsolver_set(rs, &F, 0.01, 0.1);
        for (it = 0; it < 200; ++it) {
            gsl_root_fsolver_iterate(rs);
            root = gsl_root_fsolver_root(rs);
            st = gsl_root_test_interval(gsl_root_fsolver_x_lower(rs), gsl_root_fsolver_x_upper(rs), 0, 1e-16);
            if (st == GSL_SUCCESS) break;
        }
        gsl_root_fsolver_free(rs);
        CHECK_REL(h, root, 2e-15, "sphere half time vs Brent");
        CHECK_NEAR(cd_sphere_loss(h, 1e-16), 0.5, 4e-16, "loss at the half time");
        printf("  tau_1/2 = %.17g (Brent %.17g)\n", h, root);
    }
    /* method of lines, Richardson over h, h/2, h/4, h/8 */
    {
        double loss[4][SPH_NTAU], prof[4][SPH_NTAU][SPH_NRHO], v[4], ch, wl = 0, wp = 0, wch = 0;
        int ms[4] = {50, 100, 200, 400}, q, st = GSL_SUCCESS;
        for (q = 0; q < 4 && st == GSL_SUCCESS; ++q) st = mol_solve(ms[q], loss[q], prof[q]);
        CHECK(st == GSL_SUCCESS, "MOL solved");
        for (k = 0; k < SPH_NTAU && st == GSL_SUCCESS; ++k) {
            double ref;
            for (q = 0; q < 4; ++q) v[q] = loss[q][k];
            ref = richardson(v, &ch);
            if (ch > wch) wch = ch;
            if (fabs(cd_sphere_loss(sph_taus[k], 1e-16) - ref) > wl) wl = fabs(cd_sphere_loss(sph_taus[k], 1e-16) - ref);
            for (i = 0; i < SPH_NRHO; ++i) {
                for (q = 0; q < 4; ++q) v[q] = prof[q][k][i];
                ref = richardson(v, &ch);
                if (fabs(cd_sphere_profile(sph_rhos[i], sph_taus[k], 1, 0, 400) - ref) > wp)
                    wp = fabs(cd_sphere_profile(sph_rhos[i], sph_taus[k], 1, 0, 400) - ref);
            }
        }
        CHECK(wch < 1e-8, "MOL Richardson converged (last change %.3g)", wch);
        CHECK(wl <= 1e-9, "cd_sphere_loss vs MOL at tau 0.01..0.3: %.3g", wl);
        CHECK(wp <= 1e-8, "cd_sphere_profile vs MOL: %.3g", wp);
        printf("  vs method of lines (Richardson, last change %.1g): loss %.2g, profile %.2g\n", wch, wl, wp);
    }
    CHECK_NEAR(cd_sphere_profile(1e-9, 0.05, 1, 0, 400), cd_sphere_profile(0, 0.05, 1, 0, 400), 1e-12, "profile at the centre");
    CHECK_NEAR(cd_sphere_profile(1, 0.05, 1, 0, 400), 0, 1e-12, "profile at the surface");
    CHECK(isnan(cd_sphere_loss(-1, 1e-10)) && isnan(cd_sphere_profile(1.5, 0.1, 0, 1, 10)), "NaN outside the domain");
    CHECK(cd_sphere_loss(0, 1e-10) == 0, "loss at tau = 0");
    { /* any number of terms: those that are 0 in double are not visited (2^31 - 1 of them
         per call take 40 s for the image series, 2 s for the others, at -O2) */
        static const double taus[] = {0.01, 0.1, 0.5};
        int k;
        for (k = 0; k < 3; ++k) {
            double t = taus[k], a = cd_sphere_loss_terms(t, 2147483647), b = cd_sphere_loss_short(t, 2147483647);
            double pa = cd_sphere_profile(0.5, t, 0, 1, 2147483647), pb = cd_sphere_profile(0.5, t, 0, 1, 400);
            CHECK_NEAR(a, b, 1e-14, "6.20 and 6.21 with 2^31 - 1 terms");
            CHECK_NEAR(a, cd_sphere_loss(t, 1e-16), 1e-15, "6.20 with 2^31 - 1 terms against cd_sphere_loss");
            CHECK_NEAR(pa, pb, 1e-15, "the profile with 2^31 - 1 terms and with 400");
        }
    }
}

int main(void) {
    RUN(test_lattices);
    RUN(test_identities);
    RUN(test_brute_force);
    RUN(test_completeness);
    RUN(test_steady);
    RUN(test_pairs);
    RUN(test_statuses);
    RUN(test_extreme_boxes);
    RUN(test_degenerate);
    RUN(test_conductances);
    RUN(test_sphere);
    return check_summary();
}
