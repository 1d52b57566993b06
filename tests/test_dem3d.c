/* test_dem3d.c - tests of dem.h's 3D mechanics (bonded spheres).

   References, each independent of the code under test: brute-force pair
   searches (lattice links, the Verlet list), the FCC lattice's elastic
   constants derived by hand from the bond springs (/work notes and dem.h's
   BONDS IN 3D), closed-form kinematics (free flight, Coulomb sliding into
   rolling at 5/7 of the initial speed), the bond's forces for a prescribed
   displacement or rotation worked out by hand, and the conservation laws.
   Build: make build/test_dem3d */
#include <float.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dem.h"
#include "check.h"

/* ---- a world owning every array a dem_system3d views ---- */

typedef struct world3 {
    dem_system3d s;
    dem_real *rad, *mass, *inertia, *wn[3], *wmass, *wfext[3];
    unsigned char *flag, *wmode;
    int *bi, *bj;
    void *blk[80];
    int nblk;
} world3;

static void *grab(world3 *w, size_t bytes) {
    void *p = calloc(1, bytes ? bytes : 1);
    w->blk[w->nblk++] = p;
    return p;
}
#define REALS(w, n) ((dem_real *)grab((w), sizeof(dem_real) * (size_t)(n)))
#define INTS(w, n) ((int *)grab((w), sizeof(int) * (size_t)(n)))

static void world_alloc(world3 *w, int np, int nb, int nw, int cap) {
    dem_system3d *s = &w->s;
    int i, c;
    memset(w, 0, sizeof *w);
    w->s = dem_default_system3d();
    s->p.n = np;
    s->p.x = REALS(w, np); s->p.y = REALS(w, np); s->p.z = REALS(w, np);
    s->p.vx = REALS(w, np); s->p.vy = REALS(w, np); s->p.vz = REALS(w, np);
    s->p.qw = REALS(w, np); s->p.qx = REALS(w, np); s->p.qy = REALS(w, np); s->p.qz = REALS(w, np);
    s->p.wx = REALS(w, np); s->p.wy = REALS(w, np); s->p.wz = REALS(w, np);
    s->p.fx = REALS(w, np); s->p.fy = REALS(w, np); s->p.fz = REALS(w, np);
    s->p.tx = REALS(w, np); s->p.ty = REALS(w, np); s->p.tz = REALS(w, np);
    s->p.radius = w->rad = REALS(w, np);
    s->p.mass = w->mass = REALS(w, np);
    s->p.inertia = w->inertia = REALS(w, np);
    s->p.flag = w->flag = (unsigned char *)grab(w, (size_t)np);
    for (i = 0; i < np; ++i) s->p.qw[i] = 1;
    s->b.n = nb;
    s->b.i = w->bi = INTS(w, nb); s->b.j = w->bj = INTS(w, nb);
    s->b.rest = REALS(w, nb); s->b.frame = REALS(w, (size_t)DEM_BOND_FRAME3D * (size_t)nb);
    s->b.broken = (unsigned char *)grab(w, (size_t)nb);
    s->w.n = nw;
    s->w.px = REALS(w, nw); s->w.py = REALS(w, nw); s->w.pz = REALS(w, nw);
    for (c = 0; c < 3; ++c) { w->wn[c] = REALS(w, nw); w->wfext[c] = REALS(w, nw); }
    s->w.nx = w->wn[0]; s->w.ny = w->wn[1]; s->w.nz = w->wn[2];
    s->w.vx = REALS(w, nw); s->w.vy = REALS(w, nw); s->w.vz = REALS(w, nw);
    s->w.mode = w->wmode = (unsigned char *)grab(w, (size_t)nw);
    s->w.mass = w->wmass = REALS(w, nw);
    s->w.fext_x = w->wfext[0]; s->w.fext_y = w->wfext[1]; s->w.fext_z = w->wfext[2];
    s->w.fx = REALS(w, nw); s->w.fy = REALS(w, nw); s->w.fz = REALS(w, nw);
    s->c.cap = cap;
    s->c.i = INTS(w, cap); s->c.j = INTS(w, cap); s->c.bond = INTS(w, cap);
    s->c.utx = REALS(w, cap); s->c.uty = REALS(w, cap); s->c.utz = REALS(w, cap);
    s->work_bytes = dem_work_bytes3d(s);
    s->work = grab(w, s->work_bytes);
}

static void world_free(world3 *w) {
    int k;
    for (k = 0; k < w->nblk; ++k) free(w->blk[k]);
    w->nblk = 0;
}

static void set_sphere(world3 *w, int i, double x, double y, double z, double r, double m) {
    w->s.p.x[i] = (dem_real)x; w->s.p.y[i] = (dem_real)y; w->s.p.z[i] = (dem_real)z;
    w->rad[i] = (dem_real)r; w->mass[i] = (dem_real)m;
    w->inertia[i] = dem_sphere_inertia((dem_real)m, (dem_real)r);
}

/* A bonded lattice block of unit-density spheres (r = 1, m = 1). */
static int lattice_world(world3 *w, int type, int nx, int ny, int nz, int nw, int cap) {
    dem_lattice3d L = dem_default_lattice3d();
    int n, nb, i, st;
    dem_real *x, *y, *z;
    int *li, *lj;
    L.type = type; L.nx = nx; L.ny = ny; L.nz = nz; L.radius = 1;
    if ((st = dem_lattice_counts3d(&L, &n, &nb)) != DEM_OK) return st;
    world_alloc(w, n, nb, nw, cap);
    x = w->s.p.x; y = w->s.p.y; z = w->s.p.z;
    li = w->bi; lj = w->bj;
    if ((st = dem_lattice_build3d(&L, x, y, z, n, li, lj, nb)) != DEM_OK) return st;
    for (i = 0; i < n; ++i) set_sphere(w, i, (double)x[i], (double)y[i], (double)z[i], 1, 1);
    return DEM_OK;
}

/* SplitMix64 in (0, 1), the tests' own */
static double urand(unsigned long long *s) {
    unsigned long long z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

/* A rotation quaternion of angle a about the unit axis (ux, uy, uz). */
static void quat(double a, double ux, double uy, double uz, double *q) {
    double nn = sqrt(ux * ux + uy * uy + uz * uz);
    q[0] = cos(a / 2); q[1] = sin(a / 2) * ux / nn; q[2] = sin(a / 2) * uy / nn; q[3] = sin(a / 2) * uz / nn;
}
static void qmul(const double *a, const double *b, double *c) {
    double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    c[0] = w; c[1] = x; c[2] = y; c[3] = z;
}
/* The rotation matrix of q. */
static void qmat(const double *q, double R[3][3]) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0][0] = 1 - 2 * (y * y + z * z); R[0][1] = 2 * (x * y - w * z); R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z); R[1][1] = 1 - 2 * (x * x + z * z); R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y); R[2][1] = 2 * (y * z + w * x); R[2][2] = 1 - 2 * (x * x + y * y);
}
/* Turns sphere i's orientation by the rotation q (applied in the world frame). */
static void turn_sphere(world3 *w, int i, const double *q) {
    double a[4], b[4];
    a[0] = (double)w->s.p.qw[i]; a[1] = (double)w->s.p.qx[i]; a[2] = (double)w->s.p.qy[i]; a[3] = (double)w->s.p.qz[i];
    qmul(q, a, b);
    w->s.p.qw[i] = (dem_real)b[0]; w->s.p.qx[i] = (dem_real)b[1]; w->s.p.qy[i] = (dem_real)b[2]; w->s.p.qz[i] = (dem_real)b[3];
}

/* ---- the lattices against a brute-force search ---- */

static void check_lattice(int type, int nx, int ny, int nz, int has_interior, const char *label) {
    dem_lattice3d L = dem_default_lattice3d();
    int n = 0, nb = 0, i, j, k, st, touching = 0, bad = 0, full = 0, over = 0;
    dem_real *x, *y, *z;
    int *li, *lj, *coord;
    unsigned char *adj;
    L.type = type; L.nx = nx; L.ny = ny; L.nz = nz; L.radius = (dem_real)0.5;
    st = dem_lattice_counts3d(&L, &n, &nb);
    CHECK(st == DEM_OK && n == 4 * nx * ny * nz, "%s: counts %d, n = %d", label, st, n);
    x = malloc(sizeof(dem_real) * (size_t)n); y = malloc(sizeof(dem_real) * (size_t)n);
    z = malloc(sizeof(dem_real) * (size_t)n);
    li = malloc(sizeof(int) * (size_t)nb); lj = malloc(sizeof(int) * (size_t)nb);
    coord = calloc((size_t)n, sizeof(int));
    adj = calloc((size_t)n * (size_t)n, 1);
    st = dem_lattice_build3d(&L, x, y, z, n, li, lj, nb);
    CHECK(st == DEM_OK, "%s: build %d", label, st);
    for (k = 0; k < nb; ++k) {
        if (li[k] < 0 || lj[k] >= n || li[k] >= lj[k] || adj[(size_t)li[k] * (size_t)n + (size_t)lj[k]]) { ++bad; continue; }
        adj[(size_t)li[k] * (size_t)n + (size_t)lj[k]] = 1;
        if (k > 0 && li[k] < li[k - 1]) ++bad;
    }
    for (i = 0; i < n; ++i)
        for (j = i + 1; j < n; ++j) {
            double dx = (double)(x[j] - x[i]), dy = (double)(y[j] - y[i]), dz = (double)(z[j] - z[i]);
            double d = sqrt(dx * dx + dy * dy + dz * dz);
            if (d < 1 - 1e-9) ++over;
            if (fabs(d - 1) < 1e-9) {
                ++touching; ++coord[i]; ++coord[j];
                if (!adj[(size_t)i * (size_t)n + (size_t)j]) ++bad;
            }
        }
    for (i = 0; i < n; ++i) {
        if (coord[i] > 12) ++bad;
        if (coord[i] == 12) ++full;
        if (x[i] < L.radius - 1e-12 || y[i] < L.radius - 1e-12 || z[i] < L.radius - 1e-12) ++bad;
    }
    CHECK(bad == 0 && over == 0 && touching == nb, "%s: %d bad, %d overlapping, %d touching pairs vs %d links", label,
          bad, over, touching, nb);
    /* a block of 3 cells or more each way has interior spheres with all 12 neighbours */
    CHECK(!has_interior || full > 0, "%s: no sphere has 12 neighbours", label);
    /* the volume per sphere d^3 / sqrt(2) (0.5 here): the cell volume over 4 */
    {
        double a = type == DEM_FCC3D ? sqrt(2.0) : 1, b = type == DEM_FCC3D ? sqrt(2.0) : sqrt(3.0);
        double c = type == DEM_FCC3D ? sqrt(2.0) : 2 * sqrt(2.0 / 3.0);
        CHECK_REL(dem_lattice_site_volume3d((dem_real)0.5), a * b * c / 4, 1e-14, "site volume");
    }
    free(x); free(y); free(z); free(li); free(lj); free(coord); free(adj);
}

/* A large block's link count, from small ones: each contact offset joins
   (n - |d|) cells along each axis, so the count is affine in each of nx, ny,
   nz from 1 up, and the block's count is the trilinear extension of the
   eight blocks of 1 or 2 cells each way (those agree with the brute-force
   search above). Counted at once, however large the block. */
static void check_large_counts(int type, int nx, int ny, int nz, const char *label) {
    dem_lattice3d L = dem_default_lattice3d();
    double want = 0;
    int a, b, c, n = 0, nb = 0;
    L.type = type; L.radius = (dem_real)0.5;
    for (a = 1; a <= 2; ++a)
        for (b = 1; b <= 2; ++b)
            for (c = 1; c <= 2; ++c) {
                double w = (a == 2 ? nx - 1.0 : 2.0 - nx) * (b == 2 ? ny - 1.0 : 2.0 - ny) * (c == 2 ? nz - 1.0 : 2.0 - nz);
                L.nx = a; L.ny = b; L.nz = c;
                CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_OK, "%s: counts of %dx%dx%d", label, a, b, c);
                want += w * nb;
            }
    L.nx = nx; L.ny = ny; L.nz = nz;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_OK && n == 4 * nx * ny * nz && (double)nb == want,
          "%s: %d spheres, %d links, trilinear %.17g", label, n, nb, want);
}

static void test_lattices(void) {
    dem_lattice3d L = dem_default_lattice3d();
    int n = 0, nb = 0;
    dem_real x[4], y[4], z[4];
    int li[40], lj[40];
    check_lattice(DEM_FCC3D, 3, 3, 3, 1, "fcc 3x3x3");
    check_lattice(DEM_FCC3D, 1, 2, 4, 0, "fcc 1x2x4");
    check_lattice(DEM_HCP3D, 3, 2, 3, 1, "hcp 3x2x3");
    check_lattice(DEM_HCP3D, 1, 1, 1, 0, "hcp 1x1x1");
    check_lattice(DEM_HCP3D, 2, 2, 2, 0, "hcp 2x2x2");
    check_lattice(DEM_FCC3D, 2, 1, 2, 0, "fcc 2x1x2");
    check_lattice(DEM_HCP3D, 2, 1, 1, 0, "hcp 2x1x1");
    /* capacity and invalid specs, nothing written */
    L.nx = L.ny = L.nz = 1;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_OK && n == 4 && nb == 6, "fcc cell: %d spheres %d links", n, nb);
    x[0] = 7;
    CHECK(dem_lattice_build3d(&L, x, y, z, 3, li, lj, 40) == DEM_ERR_CAPACITY && x[0] == 7, "sphere capacity");
    CHECK(dem_lattice_build3d(&L, x, y, z, 4, li, lj, 5) == DEM_ERR_CAPACITY && x[0] == 7, "link capacity");
    L.radius = (dem_real)NAN;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_ERR_INVALID_ARGUMENT, "NaN radius");
    L.radius = 1; L.type = 7;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_ERR_INVALID_ARGUMENT, "bad type");
    L.type = DEM_FCC3D; L.nx = 0;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_ERR_INVALID_ARGUMENT, "zero cells");
    L.nx = 2000; L.ny = 2000; L.nz = 2000;
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_ERR_TOO_LARGE, "too many spheres for an int");
    L.nx = 700; L.ny = 700; L.nz = 700; /* 1.37e9 spheres fit an int, their ~8.2e9 links do not */
    CHECK(dem_lattice_counts3d(&L, &n, &nb) == DEM_ERR_TOO_LARGE, "too many links for an int");
    check_large_counts(DEM_FCC3D, 300, 200, 250, "fcc 300x200x250");
    check_large_counts(DEM_HCP3D, 400, 301, 299, "hcp 400x301x299");
}

/* ---- the cylindrical core, against the definition ---- */

static void check_core(int type, const char *label) {
    dem_cylinder3d c = dem_default_cylinder3d();
    dem_lattice3d L;
    int n = 0, nl = 0, nk = 0, nlk = 0, i, j, k, st, bad = 0, touching = 0, *li, *lj, *map;
    dem_real *x, *y, *z, *x0, *y0, *z0;
    unsigned char *adj;
    double expect;
    c.radius = 3; c.z1 = 12; /* diameter : height = 1 : 2 */
    st = dem_core_lattice3d(type, (dem_real)0.5, &c, &L);
    CHECK(st == DEM_OK && dem_lattice_counts3d(&L, &n, &nl) == DEM_OK, "%s: core lattice %d", label, st);
    x = malloc(sizeof(dem_real) * (size_t)n); y = malloc(sizeof(dem_real) * (size_t)n); z = malloc(sizeof(dem_real) * (size_t)n);
    x0 = malloc(sizeof(dem_real) * (size_t)n); y0 = malloc(sizeof(dem_real) * (size_t)n); z0 = malloc(sizeof(dem_real) * (size_t)n);
    li = malloc(sizeof(int) * (size_t)nl); lj = malloc(sizeof(int) * (size_t)nl); map = malloc(sizeof(int) * (size_t)n);
    st = dem_lattice_build3d(&L, x, y, z, n, li, lj, nl);
    memcpy(x0, x, sizeof(dem_real) * (size_t)n); memcpy(y0, y, sizeof(dem_real) * (size_t)n); memcpy(z0, z, sizeof(dem_real) * (size_t)n);
    st = st || dem_cut_cylinder3d(&c, n, x, y, z, nl, li, lj, map, &nk, &nlk);
    CHECK(st == DEM_OK && nk > 0 && nk < n, "%s: cut %d, %d of %d kept", label, st, nk, n);
    /* kept: exactly the centres inside, in their order, at their places */
    for (i = 0, k = 0; i < n; ++i) {
        double dx = (double)x0[i] - c.cx, dy = (double)y0[i] - c.cy;
        int in = dx * dx + dy * dy <= c.radius * c.radius && (double)z0[i] >= c.z0 && (double)z0[i] <= c.z1;
        if (in != (map[i] >= 0) || (in && (map[i] != k || x[k] != x0[i] || y[k] != y0[i] || z[k] != z0[i]))) ++bad;
        if (in) ++k;
    }
    CHECK(bad == 0 && k == nk, "%s: %d spheres misplaced", label, bad);
    /* the whole height is used: kept centres from z0 to within a layer of z1 */
    {
        double zmin = HUGE_VAL, zmax = -HUGE_VAL;
        for (i = 0; i < nk; ++i) { if ((double)z[i] < zmin) zmin = (double)z[i]; if ((double)z[i] > zmax) zmax = (double)z[i]; }
        CHECK(zmin == 0.5 && zmax > c.z1 - 1.0, "%s: z from %g to %g (cylinder %g .. %g)", label, zmin, zmax, c.z0, c.z1);
    }
    /* links: exactly the touching kept pairs (brute force) */
    adj = calloc((size_t)nk * (size_t)nk, 1);
    for (k = 0; k < nlk; ++k) {
        if (li[k] < 0 || lj[k] >= nk || li[k] >= lj[k]) { ++bad; continue; }
        adj[(size_t)li[k] * (size_t)nk + (size_t)lj[k]] = 1;
    }
    for (i = 0; i < nk; ++i)
        for (j = i + 1; j < nk; ++j) {
            double dx = (double)(x[j] - x[i]), dy = (double)(y[j] - y[i]), dz = (double)(z[j] - z[i]);
            int t = fabs(sqrt(dx * dx + dy * dy + dz * dz) - 1) < 1e-9;
            touching += t;
            if (t != adj[(size_t)i * (size_t)nk + (size_t)j]) ++bad;
        }
    CHECK(bad == 0 && touching == nlk, "%s: %d bad links (%d touching, %d links)", label, bad, touching, nlk);
    /* the count follows the volume: pi R^2 H / V_site, within the surface's share */
    expect = 3.14159265358979 * c.radius * c.radius * (c.z1 - c.z0) / dem_lattice_site_volume3d((dem_real)0.5);
    CHECK(fabs(nk / expect - 1) < 0.1, "%s: %d spheres, volume says %.0f", label, nk, expect);
    printf("  %s core R = 3, H = 12 of r = 0.5: %d spheres (volume / V_site %.0f), %d links\n", label, nk, expect, nlk);
    free(x); free(y); free(z); free(x0); free(y0); free(z0); free(li); free(lj); free(map); free(adj);
}

static void test_core(void) {
    dem_cylinder3d c = dem_default_cylinder3d();
    dem_real x[2] = {0, 0}, y[2] = {0, 0}, z[2] = {0, 0};
    int li[1] = {0}, lj[1] = {5}, map[2], nk = 7, nlk = 7;
    dem_lattice3d L;
    CHECK(c.z1 - c.z0 == 4 * c.radius, "the default core is 1 : 2");
    check_core(DEM_FCC3D, "fcc");
    check_core(DEM_HCP3D, "hcp");
    CHECK(dem_cut_cylinder3d(&c, 2, x, y, z, 1, li, lj, map, &nk, &nlk) == DEM_ERR_INVALID_ARGUMENT && nk == 7,
          "a link naming no sphere");
    c.radius = NAN;
    CHECK(dem_cut_cylinder3d(&c, 2, x, y, z, 0, li, lj, map, &nk, &nlk) == DEM_ERR_INVALID_ARGUMENT, "NaN radius");
    CHECK(dem_core_lattice3d(DEM_FCC3D, 1, &c, &L) == DEM_ERR_INVALID_ARGUMENT, "NaN core");
}

/* ---- the FCC lattice's elastic constants ----

   Derived by hand (notes_dem3d.md; dem.h's BONDS IN 3D): with nearest
   neighbours d0 = 2 r apart, volume per sphere V = d0^3 / sqrt(2), and a
   uniform strain under which no sphere turns,
     C11 = sqrt(2) (kn + ks) / d0,  C12 = (kn - ks) / (sqrt(2) d0),
     C44 = (kn + ks) / (sqrt(2) d0). */

typedef struct strain3 { double e[3][3]; } strain3;

static double c11_of(double kn, double ks, double d0) { return sqrt(2.0) * (kn + ks) / d0; }
static double c12_of(double kn, double ks, double d0) { return (kn - ks) / (sqrt(2.0) * d0); }
static double c44_of(double kn, double ks, double d0) { return (kn + ks) / (sqrt(2.0) * d0); }

/* The block bonded at rest, then strained affinely (x -> (1 + e) x); the
   energy per volume of the interior spheres' bonds (each bond half its). */
static double strained_energy(world3 *w, const strain3 *E, double kn, double ks, int *interior) {
    dem_system3d *s = &w->s;
    int n = s->p.n, i, k, st, *deg = calloc((size_t)n, sizeof(int)), m = 0;
    double sum = 0;
    s->prm.bond_kn = kn; s->prm.bond_ks = ks; s->prm.bond_kt = 30; s->prm.bond_kb = 70;
    st = dem_bonds_init3d(s);
    CHECK(st == DEM_OK, "bonds_init %d", st);
    for (i = 0; i < n; ++i) {
        double x[3], y[3];
        int a, b;
        x[0] = (double)s->p.x[i]; x[1] = (double)s->p.y[i]; x[2] = (double)s->p.z[i];
        for (a = 0; a < 3; ++a) { y[a] = x[a]; for (b = 0; b < 3; ++b) y[a] += E->e[a][b] * x[b]; }
        s->p.x[i] = (dem_real)y[0]; s->p.y[i] = (dem_real)y[1]; s->p.z[i] = (dem_real)y[2];
    }
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK, "prepare %d", st);
    for (k = 0; k < s->b.n; ++k) { deg[s->b.i[k]]++; deg[s->b.j[k]]++; }
    for (k = 0; k < s->b.n; ++k) {
        dem_bond_state3d bs;
        int a = s->b.i[k], b = s->b.j[k];
        if (dem_bond_state_of3d(s, k, &bs) != DEM_OK) continue;
        if (deg[a] == 12) sum += 0.5 * bs.energy;
        if (deg[b] == 12) sum += 0.5 * bs.energy;
    }
    for (i = 0; i < n; ++i) m += deg[i] == 12;
    *interior = m;
    free(deg);
    return sum / ((double)m * dem_lattice_site_volume3d(1));
}

static void test_elastic_constants(void) {
    const double kn = 1e4, ks = 3e3, d0 = 2, e = 1e-6;
    double c11 = c11_of(kn, ks, d0), c12 = c12_of(kn, ks, d0), c44 = c44_of(kn, ks, d0), W, Wb, young, nu;
    strain3 E;
    world3 w;
    int interior = 0, i, k, ncx = 0, ncy = 0;
    double fx_right = 0, fy_top = 0, fmax = 0, tmax = 0, xmid, ymid;
    /* uniaxial strain e_xx = e: W = C11 e^2 / 2 */
    memset(&E, 0, sizeof E); E.e[0][0] = e;
    CHECK(lattice_world(&w, DEM_FCC3D, 3, 3, 3, 0, 8192) == DEM_OK, "lattice");
    W = strained_energy(&w, &E, kn, ks, &interior);
    CHECK(interior > 0, "interior spheres %d", interior);
    CHECK_REL(2 * W / (e * e), c11, 1e-3, "C11 from the energy");
    /* the affine state is an equilibrium of the interior (FCC is a Bravais
       lattice with inversion symmetry): no net force or torque there */
    {
        int *deg = calloc((size_t)w.s.p.n, sizeof(int));
        for (k = 0; k < w.s.b.n; ++k) { deg[w.s.b.i[k]]++; deg[w.s.b.j[k]]++; }
        for (i = 0; i < w.s.p.n; ++i) {
            double f, t;
            if (deg[i] != 12) continue;
            f = sqrt((double)(w.s.p.fx[i] * w.s.p.fx[i] + w.s.p.fy[i] * w.s.p.fy[i] + w.s.p.fz[i] * w.s.p.fz[i]));
            t = sqrt((double)(w.s.p.tx[i] * w.s.p.tx[i] + w.s.p.ty[i] * w.s.p.ty[i] + w.s.p.tz[i] * w.s.p.tz[i]));
            if (f > fmax) fmax = f;
            if (t > tmax) tmax = t;
        }
        free(deg);
    }
    CHECK(fmax < 1e-6 * kn * d0 * e && tmax < 1e-6 * kn * d0 * e, "interior force %.3g, torque %.3g (bond force %.3g)",
          fmax, tmax, kn * d0 * e);
    /* forces: the spheres beyond a plane between two layers feel only the
       bonds crossing it, each with the bulk force (the strain is affine):
       x-plane, bonds (1, +-1, 0) and (1, 0, +-1): F_x = -(kn + ks) d0 e / (2 sqrt 2);
       y-plane, bonds (+-1, 1, 0): F_y = -(kn - ks) d0 e / (2 sqrt 2), (0, 1, +-1): none */
    xmid = 1 + 1.25 * sqrt(2.0) * d0; /* between the layers 1 + a and 1 + 1.5 a, a = sqrt(2) d0 */
    ymid = xmid;
    for (i = 0; i < w.s.p.n; ++i) {
        if ((double)w.s.p.x[i] > xmid * (1 + e)) fx_right += (double)w.s.p.fx[i];
        if ((double)w.s.p.y[i] > ymid) fy_top += (double)w.s.p.fy[i];
    }
    for (k = 0; k < w.s.b.n; ++k) {
        int a = w.s.b.i[k], b = w.s.b.j[k];
        double ya = (double)w.s.p.y[a], yb = (double)w.s.p.y[b], xa = (double)w.s.p.x[a] / (1 + e),
               xb = (double)w.s.p.x[b] / (1 + e), za = (double)w.s.p.z[a], zb = (double)w.s.p.z[b];
        if ((xa - xmid) * (xb - xmid) < 0) ++ncx;
        if ((ya - ymid) * (yb - ymid) < 0 && fabs(za - zb) < 1e-9) ++ncy; /* (+-1, 1, 0) only */
    }
    CHECK(ncx > 0 && ncy > 0, "crossing bonds %d %d", ncx, ncy);
    CHECK_REL(fx_right, -(double)ncx * (kn + ks) * d0 * e / (2 * sqrt(2.0)), 1e-4, "force across an x plane (C11)");
    CHECK_REL(fy_top, -(double)ncy * (kn - ks) * d0 * e / (2 * sqrt(2.0)), 1e-4, "force across a y plane (C12)");
    world_free(&w);
    /* biaxial e_xx = e_yy = e: W = (C11 + C12) e^2 */
    memset(&E, 0, sizeof E); E.e[0][0] = e; E.e[1][1] = e;
    CHECK(lattice_world(&w, DEM_FCC3D, 3, 3, 3, 0, 8192) == DEM_OK, "lattice");
    Wb = strained_energy(&w, &E, kn, ks, &interior);
    CHECK_REL(Wb / (e * e) - c11, c12, 1e-3, "C12 from the energy");
    world_free(&w);
    /* simple shear e_xy = e_yx = e / 2 (engineering shear e): W = C44 e^2 / 2 */
    memset(&E, 0, sizeof E); E.e[0][1] = E.e[1][0] = e / 2;
    CHECK(lattice_world(&w, DEM_FCC3D, 3, 3, 3, 0, 8192) == DEM_OK, "lattice");
    W = strained_energy(&w, &E, kn, ks, &interior);
    CHECK_REL(2 * W / (e * e), c44, 1e-3, "C44 from the energy");
    world_free(&w);
    /* Young's modulus and Poisson's ratio along <100> (uniaxial stress) */
    young = (c11 - c12) * (c11 + 2 * c12) / (c11 + c12);
    nu = c12 / (c11 + c12);
    printf("  FCC, kn = %g, ks = %g, d0 = %g: C11 = %.6g, C12 = %.6g, C44 = %.6g Pa; E<100> = %.6g Pa, nu = %.6f\n", kn,
           ks, d0, c11, c12, c44, young, nu);
    CHECK(nu > 0 && nu < 0.5, "Poisson ratio %g", nu);
}

/* ---- conservation: energy O(dt^2), momenta to round-off ---- */

typedef struct run_result { double max_de, e0, dp, dl, lscale; } run_result;

static run_result conservation_run(double frac, double T) {
    world3 w;
    dem_system3d *s = &w.s;
    dem_stats3d st0, st;
    run_result out;
    memset(&st0, 0, sizeof st0); memset(&st, 0, sizeof st);
    unsigned long long seed = 42;
    double dt = 0, dcrit = 0;
    int i, ok;
    memset(&out, 0, sizeof out);
    ok = lattice_world(&w, DEM_FCC3D, 2, 2, 2, 0, 4096) == DEM_OK;
    s->prm.bond_kn = 1e4; s->prm.bond_ks = 4e3; s->prm.bond_kt = 1e3; s->prm.bond_kb = 2e3;
    s->prm.contact_kn = 1e4; s->prm.contact_kt = 1e4;
    /* radii of 0.8 .. 1 on the lattice of spacing 2: bonds whose rest length is not r_i + r_j */
    for (i = 0; i < s->p.n; ++i) {
        w.rad[i] = (dem_real)(0.8 + 0.2 * urand(&seed));
        w.inertia[i] = dem_sphere_inertia(w.mass[i], w.rad[i]);
    }
    ok = ok && dem_bonds_init3d(s) == DEM_OK;
    for (i = 0; i < s->p.n; ++i) {
        double q[4];
        s->p.vx[i] = (dem_real)(0.02 * (urand(&seed) - 0.5)); s->p.vy[i] = (dem_real)(0.02 * (urand(&seed) - 0.5));
        s->p.vz[i] = (dem_real)(0.02 * (urand(&seed) - 0.5));
        s->p.wx[i] = (dem_real)(0.02 * (urand(&seed) - 0.5)); s->p.wy[i] = (dem_real)(0.02 * (urand(&seed) - 0.5));
        s->p.wz[i] = (dem_real)(0.02 * (urand(&seed) - 0.5));
        /* a small turn of each sphere away from its bonded orientation: bending and twisting start loaded */
        quat(2e-3 * urand(&seed), urand(&seed) - 0.5, urand(&seed) - 0.5, urand(&seed) - 0.5, q);
        turn_sphere(&w, i, q);
    }
    ok = ok && dem_prepare3d(s) == DEM_OK && dem_critical_dt3d(s, &dcrit) == DEM_OK;
    dt = frac * dcrit;
    ok = ok && dem_get_stats3d(s, &st0) == DEM_OK;
    out.e0 = st0.total;
    out.lscale = 0;
    for (i = 0; i < s->p.n; ++i) out.lscale += (double)w.mass[i] * 8 * 0.02; /* |x| |v| bound */
    while (ok && s->t < T) {
        ok = dem_step3d(s, dt) == DEM_OK && dem_get_stats3d(s, &st) == DEM_OK;
        if (ok && fabs(st.total - st0.total) > out.max_de) out.max_de = fabs(st.total - st0.total);
    }
    CHECK(ok, "conservation run at %.3g dt_crit failed", frac);
    out.dp = fabs(st.px - st0.px) + fabs(st.py - st0.py) + fabs(st.pz - st0.pz);
    out.dl = fabs(st.lx - st0.lx) + fabs(st.ly - st0.ly) + fabs(st.lz - st0.lz);
    CHECK(st.n_broken_total == 0 && st.bond > 0 && st.rotational > 0, "the run loads its bonds and spins its spheres");
    world_free(&w);
    return out;
}

static void test_conservation(void) {
    const double T = 0.5;
    run_result a = conservation_run(0.2, T), b = conservation_run(0.1, T), c = conservation_run(0.05, T);
    double r1 = a.max_de / b.max_de, r2 = b.max_de / c.max_de;
    printf("  max |E - E0| / E0 over %.2f s (50 sqrt(m / kn)): %.3e (0.2 dt_crit), %.3e (0.1), %.3e (0.05); ratios %.3f %.3f\n",
           T, a.max_de / a.e0, b.max_de / b.e0, c.max_de / c.e0, r1, r2);
    printf("  |dP| %.2e %.2e %.2e kg m/s, |dL| %.2e %.2e %.2e kg m^2/s\n", a.dp, b.dp, c.dp, a.dl, b.dl, c.dl);
    /* velocity Verlet with the exact rotation of a sphere is second order: halving dt quarters the error */
    CHECK(r1 > 3.6 && r1 < 4.4 && r2 > 3.6 && r2 < 4.4, "energy error ratios %g %g (4 for O(dt^2))", r1, r2);
    CHECK(b.max_de / b.e0 < 1e-2, "energy error %g at 0.1 dt_crit", b.max_de / b.e0);
    {
        /* bounded, no drift: four times as long, the same largest error */
        run_result d = conservation_run(0.1, 4 * T);
        printf("  over %.1f s at 0.1 dt_crit: %.3e\n", 4 * T, d.max_de / d.e0);
        CHECK(d.max_de < 1.1 * b.max_de, "energy error grows: %g over %g s, %g over %g s", d.max_de, 4 * T, b.max_de, T);
    }
    /* the scale of the momenta: sum m |v| <= 32 * 0.02 kg m/s */
    CHECK(a.dp < 1e-13 && b.dp < 1e-13 && c.dp < 1e-13, "linear momentum drift %g %g %g", a.dp, b.dp, c.dp);
    /* round-off only: a few hundred to a few thousand steps of ~1e-16 each (5.4e-13 of 5.12 with
       clang -O1, 3.1e-13 with gcc -O2); a lever or torque sign error gives ~1e-2 */
    CHECK(a.dl < 1e-12 * a.lscale && c.dl < 1e-12 * c.lscale, "angular momentum drift %g %g (scale %g)", a.dl, c.dl,
          a.lscale);
}

/* ---- a bond breaking at its strength ----

   Two unit spheres (r = 1) bonded at rest 2 apart, sphere 1 then displaced
   or turned by hand; lambda = 1: R_b = 1, A = pi, I = pi / 4, J = pi / 2. */

enum { LOAD_TENSION, LOAD_SHEAR, LOAD_BEND, LOAD_TWIST };

static int pair_world(world3 *w, double kn, double ks, double kt, double kb) {
    world_alloc(w, 2, 1, 0, 16);
    set_sphere(w, 0, 0, 0, 0, 1, 1);
    set_sphere(w, 1, 2, 0, 0, 1, 1);
    w->bi[0] = 0; w->bj[0] = 1;
    w->s.prm.bond_kn = kn; w->s.prm.bond_ks = ks; w->s.prm.bond_kt = kt; w->s.prm.bond_kb = kb;
    return dem_bonds_init3d(&w->s);
}

/* 1 when the bond broke under the load amount (a displacement or an angle);
   *predicted the criterion's stress worked out by hand, *read the read-back's. */
static int load_pair(int load, double amount, double strength, double *predicted, double *read) {
    const double kn = 1e4, ks = 2e3, kt = 500, kb = 800, pi = 3.14159265358979323846;
    world3 w;
    dem_bond_state3d bs;
    double q[4], d;
    int broken, st;
    st = pair_world(&w, kn, load == LOAD_BEND ? 0 : ks, kt, kb);
    CHECK(st == DEM_OK, "pair %d", st);
    w.s.prm.bond_tensile_strength = load == LOAD_TENSION || load == LOAD_BEND ? strength : HUGE_VAL;
    w.s.prm.bond_shear_strength = load == LOAD_SHEAR || load == LOAD_TWIST ? strength : HUGE_VAL;
    switch (load) {
    case LOAD_TENSION: /* sigma = kn delta / A */
        w.s.p.x[1] = (dem_real)(2 + amount);
        *predicted = kn * amount / pi;
        break;
    case LOAD_SHEAR: /* pure transverse offset delta: |F_s| = ks d0^3 delta / d^3, tau = |F_s| / A */
        w.s.p.y[1] = (dem_real)amount;
        d = sqrt(4 + amount * amount);
        *predicted = ks * 8 * amount / (d * d * d) / pi;
        break;
    case LOAD_BEND: /* a turn beta about z: M_b = 2 kb sin(beta / 2), sigma = M_b R / I */
        quat(amount, 0, 0, 1, q);
        turn_sphere(&w, 1, q);
        *predicted = 2 * kb * sin(amount / 2) * 4 / pi;
        break;
    default: /* a turn phi about the bond: M_t = 2 kt sin(phi / 2), tau = M_t R / J */
        quat(amount, 1, 0, 0, q);
        turn_sphere(&w, 1, q);
        *predicted = 2 * kt * sin(amount / 2) * 2 / pi;
        break;
    }
    memset(&bs, 0, sizeof bs);
    st = dem_bond_state_of3d(&w.s, 0, &bs);
    CHECK(st == DEM_OK, "bond state %d", st);
    *read = load == LOAD_TENSION || load == LOAD_BEND ? bs.sigma : bs.tau;
    st = dem_prepare3d(&w.s);
    CHECK(st == DEM_OK, "prepare %d", st);
    broken = w.s.b.broken[0];
    CHECK(w.s.n_broken_total == broken, "counted %ld", w.s.n_broken_total);
    world_free(&w);
    return broken;
}

/* The load at which the hand-worked stress reaches the strength (bisection). */
static double load_at(int load, double strength) {
    double lo = 0, hi = load == LOAD_BEND || load == LOAD_TWIST ? 3.0 : 1.0, p;
    int it;
    for (it = 0; it < 200; ++it) {
        double mid = 0.5 * (lo + hi);
        const double kn = 1e4, ks = 2e3, kt = 500, kb = 800, pi = 3.14159265358979323846;
        double d = sqrt(4 + mid * mid);
        p = load == LOAD_TENSION ? kn * mid / pi : load == LOAD_SHEAR ? ks * 8 * mid / (d * d * d) / pi
            : load == LOAD_BEND ? 2 * kb * sin(mid / 2) * 4 / pi : 2 * kt * sin(mid / 2) * 2 / pi;
        if (p < strength) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
}

static void test_bond_breaking(void) {
    const char *name[4] = {"tension", "shear", "bending", "twisting"};
    const double strength[4] = {100, 60, 150, 90};
    int load;
    for (load = LOAD_TENSION; load <= LOAD_TWIST; ++load) {
        double a = load_at(load, strength[load]), p_lo, r_lo, p_hi, r_hi;
        int below = load_pair(load, 0.99 * a, strength[load], &p_lo, &r_lo);
        int above = load_pair(load, 1.01 * a, strength[load], &p_hi, &r_hi);
        CHECK(!below && above, "%s: below %d, above %d (load %g)", name[load], below, above, a);
        CHECK_REL(r_lo, p_lo, 1e-9, name[load]);
        CHECK_REL(r_hi, p_hi, 1e-9, name[load]);
    }
}

/* ---- objectivity: a rigid turn of a bonded pair loads nothing ---- */

static void turn_world(world3 *w, const double *q) {
    double R[3][3];
    int i, a;
    qmat(q, R);
    for (i = 0; i < w->s.p.n; ++i) {
        double x[3], y[3];
        x[0] = (double)w->s.p.x[i]; x[1] = (double)w->s.p.y[i]; x[2] = (double)w->s.p.z[i];
        for (a = 0; a < 3; ++a) y[a] = R[a][0] * x[0] + R[a][1] * x[1] + R[a][2] * x[2];
        w->s.p.x[i] = (dem_real)y[0]; w->s.p.y[i] = (dem_real)y[1]; w->s.p.z[i] = (dem_real)y[2];
        turn_sphere(w, i, q);
    }
}

static void test_objectivity(void) {
    world3 w;
    dem_bond_state3d b0, b1;
    double q[4], R[3][3], f0[3], t0[3], scale = 1e4 * 2;
    int st, a, turn;
    memset(&b0, 0, sizeof b0); memset(&b1, 0, sizeof b1);
    /* unloaded: any rigid turn, however large, leaves every spring at rest */
    for (turn = 0; turn < 3; ++turn) {
        st = pair_world(&w, 1e4, 2e3, 500, 800);
        quat(turn == 0 ? 0.3 : turn == 1 ? 2.0 : 3.1, 0.2 + turn, -0.7, 0.4, q);
        turn_world(&w, q);
        st = st || dem_prepare3d(&w.s) || dem_bond_state_of3d(&w.s, 0, &b1);
        CHECK(st == DEM_OK, "pair %d", st);
        CHECK(fabs(b1.fn) < 1e-11 * scale && b1.fs < 1e-11 * scale && b1.mt < 1e-11 * scale && b1.mb < 1e-11 * scale,
              "turn %d: fn %g fs %g mt %g mb %g", turn, b1.fn, b1.fs, b1.mt, b1.mb);
        CHECK(fabs((double)w.s.p.fx[1]) + fabs((double)w.s.p.fy[1]) + fabs((double)w.s.p.tz[0]) < 1e-11 * scale,
              "turn %d: forces", turn);
        world_free(&w);
    }
    /* loaded: the same turn applied to a stretched, sheared, bent and twisted
       bond turns its forces with it and changes none of its magnitudes */
    st = pair_world(&w, 1e4, 2e3, 500, 800);
    w.s.p.x[1] = (dem_real)2.01; w.s.p.y[1] = (dem_real)0.02; w.s.p.z[1] = (dem_real)-0.01;
    quat(0.05, 0.3, 1, -0.2, q);
    turn_sphere(&w, 1, q);
    st = st || dem_prepare3d(&w.s) || dem_bond_state_of3d(&w.s, 0, &b0);
    f0[0] = (double)w.s.p.fx[1]; f0[1] = (double)w.s.p.fy[1]; f0[2] = (double)w.s.p.fz[1];
    t0[0] = (double)w.s.p.tx[0]; t0[1] = (double)w.s.p.ty[0]; t0[2] = (double)w.s.p.tz[0];
    quat(1.7, -0.4, 0.5, 0.8, q);
    turn_world(&w, q);
    st = st || dem_prepare3d(&w.s) || dem_bond_state_of3d(&w.s, 0, &b1);
    CHECK(st == DEM_OK, "loaded pair %d", st);
    CHECK(b0.fn > 0 && b0.fs > 0 && b0.mt > 0 && b0.mb > 0, "all four springs loaded");
    CHECK_REL(b1.fn, b0.fn, 1e-9, "fn"); CHECK_REL(b1.fs, b0.fs, 1e-9, "fs");
    CHECK_REL(b1.mt, b0.mt, 1e-9, "mt"); CHECK_REL(b1.mb, b0.mb, 1e-9, "mb");
    CHECK_REL(b1.energy, b0.energy, 1e-9, "energy");
    qmat(q, R);
    for (a = 0; a < 3; ++a) {
        double f = R[a][0] * f0[0] + R[a][1] * f0[1] + R[a][2] * f0[2];
        double t = R[a][0] * t0[0] + R[a][1] * t0[1] + R[a][2] * t0[2];
        double fa = a == 0 ? (double)w.s.p.fx[1] : a == 1 ? (double)w.s.p.fy[1] : (double)w.s.p.fz[1];
        double ta = a == 0 ? (double)w.s.p.tx[0] : a == 1 ? (double)w.s.p.ty[0] : (double)w.s.p.tz[0];
        CHECK_NEAR(fa, f, 1e-9 * scale, "force turns with the pair");
        CHECK_NEAR(ta, t, 1e-9 * scale, "torque turns with the pair");
    }
    world_free(&w);
}

/* ---- Coulomb sliding on a wall ----

   A sphere (r = 0.5, m = 1, I = 2 m r^2 / 5) resting on the floor z = 0 at
   its equilibrium overlap m g / kn, launched at v0 along x without spin:
   while it slides, friction mu m g decelerates it at mu g and spins it up at
   5 mu g / (2 r), until v = omega r at t* = 2 v0 / (7 mu g), v = 5 v0 / 7. */

static void test_coulomb_sliding(void) {
    const double g = 9.81, mu = 0.3, v0 = 2, r = 0.5, m = 1, kn = 1e6;
    const double tstar = 2 * v0 / (7 * mu * g);
    world3 w;
    dem_system3d *s = &w.s;
    double dt, dcrit = 0, v1 = 0, t1 = 0, v2 = 0, t2 = 0, fx_wall = 0, fz_wall = 0;
    int st, ok = 1;
    world_alloc(&w, 1, 0, 1, 8);
    set_sphere(&w, 0, 0, 0, r - m * g / kn, r, m);
    w.wn[2][0] = 1;
    s->p.vx[0] = (dem_real)v0;
    s->prm.gravity_z = -g; s->prm.contact_kn = kn; s->prm.contact_kt = kn; s->prm.wall_friction = mu;
    s->prm.restitution = 1; s->prm.skin = 0.05;
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK && dem_critical_dt3d(s, &dcrit) == DEM_OK, "prepare %d", st);
    dt = 0.05 * dcrit;
    while (ok && s->t < 1.5 * tstar) {
        ok = dem_step3d(s, dt) == DEM_OK;
        if (t1 == 0 && s->t > 0.2 * tstar) { t1 = s->t; v1 = (double)s->p.vx[0]; }
        if (t2 == 0 && s->t > 0.8 * tstar) {
            t2 = s->t; v2 = (double)s->p.vx[0];
            fx_wall = (double)s->w.fx[0]; fz_wall = (double)s->w.fz[0];
        }
    }
    CHECK(ok, "sliding run");
    printf("  sliding: deceleration %.9g (mu g = %.9g), wall friction %.9g N (mu N = %.9g), final v %.9g (5 v0 / 7 = %.9g)\n",
           (v1 - v2) / (t2 - t1), mu * g, fx_wall, -mu * fz_wall, (double)s->p.vx[0], 5 * v0 / 7);
    CHECK_REL((v1 - v2) / (t2 - t1), mu * g, 1e-6, "deceleration mu g while sliding");
    CHECK_REL(fz_wall, -m * g, 1e-6, "normal force m g on the wall");
    CHECK_REL(fx_wall, -mu * fz_wall, 1e-9, "friction force mu N on the wall");
    CHECK_REL((double)s->p.vx[0], 5 * v0 / 7, 1e-3, "rolling at 5 v0 / 7");
    /* rolling: the stuck tangential spring, undamped, rings about v = omega r */
    CHECK_REL((double)s->p.wy[0] * r, (double)s->p.vx[0], 5e-3, "rolling without slip, v = omega r");
    world_free(&w);
}

/* ---- a frictional pair keeps its angular momentum ----

   Two overlapping unbonded spheres of unequal radii, one spinning, sliding
   past each other with friction: no external torque, so the total angular
   momentum about the origin is constant to round-off (the tangential force
   acts at one contact point for both spheres). */
static void test_friction_angular_momentum(void) {
    world3 w;
    dem_system3d *s = &w.s;
    dem_stats3d a, b;
    double dl, lscale;
    int st = DEM_OK, k, touching = 0;
    world_alloc(&w, 2, 0, 0, 4);
    set_sphere(&w, 0, 0, 0, 0, 1, 1);
    set_sphere(&w, 1, 1.9, 0.1, 0, 1.1, 1.3);
    s->prm.contact_kn = 1e3; s->prm.contact_kt = 1e3; s->prm.friction = 0.5;
    s->p.vy[1] = 0.5; s->p.vx[0] = 0.1; s->p.wz[0] = 1; s->p.wx[1] = -0.7;
    CHECK(dem_prepare3d(s) == DEM_OK && dem_get_stats3d(s, &a) == DEM_OK, "prepare");
    for (k = 0; k < 200 && st == DEM_OK; ++k) {
        st = dem_step3d(s, 1e-3);
        touching += dem_get_stats3d(s, &b) == DEM_OK && b.n_touching > 0;
    }
    CHECK(st == DEM_OK && dem_get_stats3d(s, &b) == DEM_OK, "run %d", st);
    CHECK(touching > 20, "the spheres touch for %d of 200 steps", touching);
    dl = fabs(b.lx - a.lx) + fabs(b.ly - a.ly) + fabs(b.lz - a.lz);
    lscale = fabs(a.lx) + fabs(a.ly) + fabs(a.lz);
    printf("  frictional pair: angular momentum change %.3g of %.3g\n", dl, lscale);
    CHECK(dl < 1e-12 * lscale, "angular momentum kept by friction: change %g of %g", dl, lscale);
    world_free(&w);
}

/* ---- the tangential spring turns with the contact plane ----

   Two touching unbonded spheres with a stuck tangential spring u_t = u t
   (t across n); the pair turned rigidly by 30 degrees in the plane of n and
   t. The spring must come out as Q u_t: in the new plane, its length kept,
   so the force is kn overlap along the new n plus -kt Q u_t. */

static void test_contact_history_turns(void) {
    const double pi = 3.14159265358979323846, a = pi / 6, u = 1e-4, kn = 1e4, kt = 5e3, ov = 0.01;
    world3 w;
    dem_system3d *s = &w.s;
    double f[3], want[3], qt[3], ut[3];
    int st, k, h;
    world_alloc(&w, 2, 0, 0, 8);
    set_sphere(&w, 0, 0, 0, 0, 1, 1);
    set_sphere(&w, 1, 2 - ov, 0, 0, 1, 1);
    s->prm.contact_kn = kn; s->prm.contact_kt = kt; s->prm.friction = 1; s->prm.restitution = 1;
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK && s->c.n == 1 && s->n_touching == 1, "touching pair %d", st);
    s->c.utx[0] = 0; s->c.uty[0] = (dem_real)u; s->c.utz[0] = 0; /* t = y, n = x */
    /* turn both centres about z by a: n = (cos a, sin a, 0), Q t = (-sin a, cos a, 0) */
    s->p.x[1] = (dem_real)((2 - ov) * cos(a)); s->p.y[1] = (dem_real)((2 - ov) * sin(a));
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK && s->c.n == 1, "turned pair %d", st);
    ut[0] = (double)s->c.utx[0]; ut[1] = (double)s->c.uty[0]; ut[2] = (double)s->c.utz[0];
    qt[0] = -sin(a) * u; qt[1] = cos(a) * u; qt[2] = 0;
    for (h = 0; h < 3; ++h) CHECK_NEAR(ut[h], qt[h], 1e-12 * u, "u_t turned with the plane");
    f[0] = (double)s->p.fx[1]; f[1] = (double)s->p.fy[1]; f[2] = (double)s->p.fz[1];
    want[0] = kn * ov * cos(a) - kt * qt[0]; want[1] = kn * ov * sin(a) - kt * qt[1]; want[2] = 0;
    for (k = 0; k < 3; ++k) CHECK_NEAR(f[k], want[k], 1e-9 * kn * ov, "contact force after the turn");
    world_free(&w);
}

/* ---- plane walls driven by force and by velocity ----

   A sphere (r = 0.5, m = 1) squeezed between the floor z = 0 and a
   force-driven lid (mass 1, applied force -F along z), contacts damped
   (e = 0.3): at rest each contact carries F, the overlaps are F / kn, so
   the lid sits at 2 r - 2 F / kn. Then the floor, velocity-driven, moves
   sideways at 0.1 m/s for 1 s: its point moves by exactly 0.1 m. */

static void test_walls(void) {
    const double F = 10, kn = 1e4, r = 0.5;
    world3 w;
    dem_system3d *s = &w.s;
    double dcrit = 0, dt;
    int st = DEM_OK, k;
    world_alloc(&w, 1, 0, 2, 8);
    set_sphere(&w, 0, 0, 0, r, r, 1);
    w.wn[2][0] = 1;                                     /* floor z = 0, normal +z */
    w.wn[2][1] = -1; s->w.pz[1] = (dem_real)(2 * r);    /* lid, normal -z */
    w.wmode[1] = DEM_WALL_FORCE; w.wmass[1] = 1; w.wfext[2][1] = (dem_real)-F;
    s->prm.contact_kn = kn; s->prm.contact_kt = kn; s->prm.restitution = 0.3; s->prm.skin = 0.05;
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK && dem_critical_dt3d(s, &dcrit) == DEM_OK, "prepare %d", st);
    dt = 0.05 * dcrit;
    for (k = 0; k < 20000 && st == DEM_OK; ++k) st = dem_step3d(s, dt);
    CHECK(st == DEM_OK, "squeeze %d", st);
    CHECK_REL((double)s->w.fz[1], F, 1e-6, "the sphere holds the lid up with F");
    CHECK_REL((double)s->w.fz[0], -F, 1e-6, "and presses the floor with F");
    CHECK_NEAR((double)s->w.pz[1], 2 * r - 2 * F / kn, 1e-8, "the lid at 2 r - 2 F / kn");
    s->w.vx[0] = (dem_real)0.1;
    for (k = 0; k < 1000 && st == DEM_OK; ++k) st = dem_step3d(s, 1e-3 < dt ? 1e-3 : dt);
    CHECK(st == DEM_OK, "sliding floor %d", st);
    CHECK_NEAR((double)s->w.px[0], 0.1 * 1000 * (1e-3 < dt ? 1e-3 : dt), 1e-12, "a velocity-driven wall moves at its velocity");
    world_free(&w);
}

/* ---- local damping: a falling sphere accelerates at (1 - alpha) g ---- */

static void test_damping(void) {
    world3 w;
    dem_system3d *s = &w.s;
    const double g = 9.81, al = 0.3, v0 = -1e-9;
    int k, st = DEM_OK;
    world_alloc(&w, 1, 0, 0, 4);
    set_sphere(&w, 0, 0, 0, 0, 0.5, 2);
    s->p.vz[0] = (dem_real)v0; /* moving down: the damping (against v) already acts at the first evaluation */
    s->prm.gravity_z = -g; s->prm.local_damping = al; s->prm.skin = 100;
    st = dem_prepare3d(s);
    for (k = 0; k < 100 && st == DEM_OK; ++k) st = dem_step3d(s, 0.01);
    CHECK(st == DEM_OK, "fall %d", st);
    CHECK_NEAR((double)s->p.vz[0], v0 - (1 - al) * g * 1.0, 1e-12, "v = v0 - (1 - alpha) g t");
    CHECK_NEAR((double)s->p.vx[0], 0, 0, "no sideways drift");
    world_free(&w);
}

/* ---- the Verlet list against a brute-force search ---- */

static void list_against_brute_force(const dem_system3d *s, double cut_extra, const char *label) {
    int n = s->p.n, i, j, k, missing = 0, extra = 0, wall_missing = 0, wall_extra = 0, want = 0, wall_want = 0;
    unsigned char *in = calloc((size_t)n * (size_t)n, 1), *win = calloc((size_t)n * (size_t)(s->w.n + 1), 1);
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], b = s->c.j[k];
        if (b >= 0) {
            if (a >= b || in[(size_t)a * (size_t)n + (size_t)b]) ++extra;
            in[(size_t)a * (size_t)n + (size_t)b] = 1;
        } else {
            win[(size_t)a * (size_t)s->w.n + (size_t)(-1 - b)] = 1;
        }
    }
    for (i = 0; i < n; ++i) {
        for (j = i + 1; j < n; ++j) {
            double dx = (double)s->p.x[j] - (double)s->p.x[i], dy = (double)s->p.y[j] - (double)s->p.y[i];
            double dz = (double)s->p.z[j] - (double)s->p.z[i], d = sqrt(dx * dx + dy * dy + dz * dz);
            double cut = (double)s->p.radius[i] + (double)s->p.radius[j] + cut_extra;
            int listed = in[(size_t)i * (size_t)n + (size_t)j];
            if (d < cut) ++want;
            if (d < cut && !listed) ++missing;
            if (cut_extra == s->prm.skin && d >= cut && listed) ++extra;
        }
        for (k = 0; k < s->w.n; ++k) {
            double gap = ((double)s->p.x[i] - (double)s->w.px[k]) * (double)s->w.nx[k] +
                         ((double)s->p.y[i] - (double)s->w.py[k]) * (double)s->w.ny[k] +
                         ((double)s->p.z[i] - (double)s->w.pz[k]) * (double)s->w.nz[k];
            int listed = win[(size_t)i * (size_t)s->w.n + (size_t)k];
            if (gap < (double)s->p.radius[i] + cut_extra) { ++wall_want; if (!listed) ++wall_missing; }
            else if (cut_extra == s->prm.skin && listed) ++wall_extra;
        }
    }
    CHECK(want > 0 && missing == 0 && extra == 0 && wall_missing == 0 && wall_extra == 0,
          "%s: %d pairs wanted, %d missing, %d extra; walls %d wanted, %d missing, %d extra", label, want, missing, extra,
          wall_want, wall_missing, wall_extra);
    free(in); free(win);
}

static void grid_case(int far) {
    dem_pack_spec sp = dem_default_pack_spec();
    world3 w;
    dem_system3d *s = &w.s;
    double box[6] = {0, 0, 0, 0, 0, 0};
    void *pw;
    unsigned long long seed = 7;
    int i, st, n = 300, k, ok = 1;
    sp.n = n; sp.r_min = 0.5; sp.r_max = 1; sp.seed = 3;
    world_alloc(&w, n + far, 0, 2, 40 * (n + far));
    pw = malloc(dem_pack3d_work_bytes(n));
    st = dem_random_pack3d(&sp, s->p.x, s->p.y, s->p.z, w.rad, pw, dem_pack3d_work_bytes(n), box);
    free(pw);
    CHECK(st == DEM_OK, "pack %d", st);
    for (i = 0; i < n; ++i) set_sphere(&w, i, (double)s->p.x[i], (double)s->p.y[i], (double)s->p.z[i], (double)w.rad[i], 1);
    /* a few spheres far away stretch the box, so that the cells must grow */
    for (i = n; i < n + far; ++i) set_sphere(&w, i, 1e4 * (i - n + 1), -3e3, 5e3, 0.7, 1);
    /* the floor, and a tilted wall across the corner x = z = 0 (0.6 x + 0.8 z = 0.5):
       within reach of the corner's spheres, overlapping none by more than 0.3 */
    w.wn[2][0] = 1;
    w.wn[0][1] = (dem_real)0.6; w.wn[1][1] = (dem_real)0.0; w.wn[2][1] = (dem_real)0.8;
    s->w.px[1] = (dem_real)0.3; s->w.pz[1] = (dem_real)0.4;
    s->prm.skin = 0.3;
    s->prm.contact_kn = 1e3; s->prm.contact_kt = 1e3; s->prm.restitution = 0.8; s->prm.friction = 0.4;
    st = dem_prepare3d(s);
    CHECK(st == DEM_OK, "prepare %d", st);
    list_against_brute_force(s, s->prm.skin, "after prepare");
    /* moving: every pair closer than r_i + r_j must stay listed through the rebuilds */
    for (i = 0; i < n + far; ++i) {
        s->p.vx[i] = (dem_real)(0.5 * (urand(&seed) - 0.5)); s->p.vy[i] = (dem_real)(0.5 * (urand(&seed) - 0.5));
        s->p.vz[i] = (dem_real)(0.5 * (urand(&seed) - 0.5));
    }
    s->prm.gravity_z = -1; /* the packing falls onto the floor and stays in touch */
    for (k = 0; k < 1000 && ok; ++k) ok = (st = dem_step3d(s, 0.01)) == DEM_OK;
    CHECK(ok && s->rebuilds > 2, "run: status %d at step %d, rebuilds %ld", st, k, s->rebuilds);
    list_against_brute_force(s, 0, "touching pairs after the run");
    world_free(&w);
}

/* A packing in a box (cells 2 r_max + skin wide), then the same with three
   spheres far away, which make the grid coarsen to stay within 2n + 16 cells. */
static void test_grid(void) {
    grid_case(0);
    grid_case(3);
}

/* ---- a GenGeo 3D file (python3-gengeo's InsertGenerator3D) in the 3D system ---- */

#include "examples/support/geometry.h"

static void test_gengeo3d(void) {
    char path[512];
    const char *f = __FILE__, *slash = strrchr(f, '/'), *env = getenv("COALDIFF_TEST_DATA");
    sup_geometry g;
    sup_geometry_error e;
    world3 w;
    dem_system3d *s = &w.s;
    FILE *t;
    int st, i, k, bad = 0, ok = 1;
    long where = -1;
    if (env && *env) snprintf(path, sizeof path, "%s/gengeo_random3d.geo", env);
    else if (slash) snprintf(path, sizeof path, "%.*sdata/gengeo_random3d.geo", (int)(slash - f + 1), f);
    else snprintf(path, sizeof path, "tests/data/gengeo_random3d.geo");
    if (!(t = fopen(path, "rb"))) snprintf(path, sizeof path, "tests/data/gengeo_random3d.geo");
    else fclose(t);
    memset(&g, 0, sizeof g);
    st = sup_geometry_load_any(path, &g, &e);
    if (!CHECK(st == SUP_GEOMETRY_OK && g.dim == 3, "%s: %s", path, e.msg)) return;
    CHECK(g.np == 337 && g.nb == 883, "counts %d %d", g.np, g.nb);
    world_alloc(&w, g.np, g.nb, 0, 20 * g.np);
    for (i = 0; i < g.np; ++i)
        set_sphere(&w, i, g.x[i], g.y[i], g.z[i], g.radius[i], 4.0 / 3.0 * 3.14159265358979 * g.radius[i] * g.radius[i] * g.radius[i]);
    for (k = 0; k < g.nb; ++k) { w.bi[k] = g.bi[k]; w.bj[k] = g.bj[k]; }
    s->prm.bond_kn = 1e3; s->prm.bond_ks = 300; s->prm.bond_kt = 10; s->prm.bond_kb = 10;
    s->prm.contact_kn = 1e3; s->prm.contact_kt = 300; s->prm.skin = 0.05;
    st = dem_check_unbonded3d(s, &where);
    CHECK(st == DEM_OK, "check_unbonded %d at %ld", st, where);
    st = dem_bonds_init3d(s);
    CHECK(st == DEM_OK && dem_check3d(s, &where) == DEM_OK && dem_prepare3d(s) == DEM_OK, "bonded %d", st);
    /* GenGeo bonds the pairs within 1e-5 of touching: the rest lengths say so */
    for (k = 0; k < g.nb; ++k)
        if (fabs((double)s->b.rest[k] - g.radius[g.bi[k]] - g.radius[g.bj[k]]) > 1e-5) ++bad;
    CHECK(bad == 0, "%d bonds not at touching distance", bad);
    /* at rest it stays at rest: no bond breaks, no energy appears */
    for (k = 0; k < 200 && ok; ++k) ok = dem_step3d(s, 1e-4) == DEM_OK;
    {
        dem_stats3d sts;
        memset(&sts, 0, sizeof sts);
        CHECK(ok && dem_get_stats3d(s, &sts) == DEM_OK && sts.n_broken_total == 0 && sts.total < 1e-3,
              "the GenGeo sample at rest: energy %g", sts.total);
    }
    world_free(&w);
    sup_geometry_free(&g);
}

/* ---- the extremes: empty and single systems, capacities, refusals ---- */

static void test_extremes(void) {
    world3 w;
    dem_system3d *s = &w.s, copy;
    dem_stats3d sts;
    double dt = 0;
    long where = -1;
    int st, k;
    unsigned char *snap;
    /* zero spheres: everything succeeds and nothing moves */
    world_alloc(&w, 0, 0, 0, 0);
    CHECK(s->work_bytes > 0, "an empty system still needs its grid's header");
    CHECK(dem_check3d(s, &where) == DEM_OK && dem_prepare3d(s) == DEM_OK, "empty prepare");
    CHECK(dem_critical_dt3d(s, &dt) == DEM_OK && dt == HUGE_VAL, "no spheres: no limit");
    CHECK(dem_step3d(s, 1e-3) == DEM_OK && dem_get_stats3d(s, &sts) == DEM_OK && sts.total == 0 && sts.t == 1e-3,
          "empty step");
    world_free(&w);
    /* one sphere in free flight: velocity Verlet is exact for a constant force */
    world_alloc(&w, 1, 0, 0, 4);
    set_sphere(&w, 0, 1, 2, 3, 0.5, 2);
    s->p.vx[0] = 1; s->p.vz[0] = 4; s->p.wx[0] = 3; s->p.wz[0] = -2;
    s->prm.gravity_z = -9.81; s->prm.skin = 10;
    CHECK(dem_prepare3d(s) == DEM_OK, "one sphere");
    for (k = 0; k < 100; ++k) st = dem_step3d(s, 0.01);
    CHECK(st == DEM_OK, "free flight %d", st);
    CHECK_NEAR((double)s->p.x[0], 1 + 1.0, 1e-12, "x = x0 + v t");
    CHECK_NEAR((double)s->p.z[0], 3 + 4.0 - 0.5 * 9.81, 1e-12, "z = z0 + v t - g t^2 / 2");
    /* free rotation at constant omega: the exponential map turns by |omega| t exactly */
    {
        double wn = sqrt(13.0), ang = wn * 1.0, qw = (double)s->p.qw[0], qv = (double)s->p.qx[0];
        CHECK_NEAR(qw, cos(ang / 2), 1e-12, "q_w = cos(|omega| t / 2)");
        CHECK_NEAR(qv, sin(ang / 2) * 3 / wn, 1e-12, "q_x = sin(|omega| t / 2) omega_x / |omega|");
    }
    /* refusals before anything moves, nothing changed */
    snap = malloc(sizeof(dem_real) * 24);
    memcpy(snap, s->p.x, sizeof(dem_real));
    copy = *s;
    CHECK(dem_step3d(s, NAN) == DEM_ERR_BAD_STEP && dem_step3d(s, -1) == DEM_ERR_BAD_STEP, "bad dt");
    s->prm.contact_kn = NAN;
    CHECK(dem_step3d(s, 0.01) == DEM_ERR_BAD_PARAMS && dem_check3d(s, &where) == DEM_ERR_BAD_PARAMS && where == -1,
          "NaN parameter");
    s->prm.contact_kn = 1e6;
    CHECK(dem_step3d(s, 0.01) == DEM_ERR_UNSTABLE, "dt above dem_critical_dt3d");
    CHECK(memcmp(snap, s->p.x, sizeof(dem_real)) == 0 && s->t == copy.t, "refused steps change nothing");
    s->prm.contact_kn = 1;
    s->work_bytes -= 1;
    CHECK(dem_step3d(s, 0.01) == DEM_ERR_WORK_SIZE && dem_check3d(s, &where) == DEM_ERR_WORK_SIZE, "short work block");
    s->work_bytes += 1;
    s->work = (char *)s->work + 1;
    CHECK(dem_check3d(s, &where) == DEM_ERR_INVALID_ARGUMENT, "misaligned work block");
    s->work = (char *)s->work - 1;
    s->p.n = 2;
    CHECK(dem_step3d(s, 0.001) == DEM_ERR_WORK_SIZE || dem_step3d(s, 0.001) == DEM_ERR_NOT_PREPARED, "changed count");
    s->p.n = 1;
    free(snap);
    world_free(&w);
    /* NaN and bad inputs refused by dem_check3d and dem_prepare3d, each with its status and index */
    for (k = 0; k < 8; ++k) {
        int want;
        world_alloc(&w, 3, 2, 1, 16);
        set_sphere(&w, 0, 0, 0, 0, 1, 1); set_sphere(&w, 1, 2, 0, 0, 1, 1); set_sphere(&w, 2, 4, 0, 0, 1, 1);
        w.bi[0] = 0; w.bj[0] = 1; w.bi[1] = 1; w.bj[1] = 2;
        w.wn[2][0] = 1; s->w.pz[0] = -1;
        CHECK(dem_bonds_init3d(s) == DEM_OK, "bonds");
        switch (k) {
        case 0: s->p.y[2] = (dem_real)NAN; want = DEM_ERR_BAD_STATE; break;
        case 1: w.rad[1] = (dem_real)NAN; want = DEM_ERR_BAD_PARTICLE; break;
        case 2: s->p.qw[2] = (dem_real)0.5; want = DEM_ERR_BAD_STATE; break;
        case 3: s->p.wz[1] = (dem_real)INFINITY; want = DEM_ERR_BAD_STATE; break;
        case 4: w.wn[2][0] = (dem_real)NAN; want = DEM_ERR_BAD_WALL; break;
        case 5: w.bi[1] = 0; w.bj[1] = 1; want = DEM_ERR_BAD_BOND; break; /* the pair 0-1 twice */
        case 6: s->b.frame[DEM_BOND_FRAME3D + 7] = (dem_real)NAN; want = DEM_ERR_BAD_BOND; break;
        default: w.inertia[0] = 0; want = DEM_ERR_BAD_PARTICLE; break;
        }
        st = dem_check3d(s, &where);
        CHECK(st == want, "case %d: status %d, want %d", k, st, want);
        CHECK(where == (k == 0 || k == 2 ? 2 : k == 1 || k == 3 ? 1 : k == 4 ? 0 : k == 5 || k == 6 ? 1 : 0),
              "case %d: at %ld", k, where);
        CHECK(dem_prepare3d(s) == want && dem_step3d(s, 1e-3) == DEM_ERR_NOT_PREPARED, "case %d refused", k);
        world_free(&w);
    }
    /* capacities: a full contact list (nothing changed), a full broken-bond list (all counted) */
    CHECK(lattice_world(&w, DEM_FCC3D, 1, 1, 1, 0, 3) == DEM_OK, "cell");
    s->b.broken[0] = 1; /* bonded afresh: intact, as dem_bonds_init in 2D */
    CHECK(dem_bonds_init3d(s) == DEM_OK && s->b.broken[0] == 0, "bonds, every one intact");
    s->c.n = 0;
    CHECK(dem_prepare3d(s) == DEM_ERR_CAPACITY && s->c.n == 0, "contact capacity");
    world_free(&w);
    CHECK(lattice_world(&w, DEM_FCC3D, 1, 1, 1, 0, 64) == DEM_OK, "cell");
    {
        int list[2] = {-1, -1};
        CHECK(dem_bonds_init3d(s) == DEM_OK, "bonds");
        s->broken_list = list; s->broken_cap = 2;
        s->p.x[0] = -1; /* stretches sphere 0's three bonds */
        s->prm.bond_tensile_strength = 1e-3;
        st = dem_prepare3d(s);
        CHECK(st == DEM_OK && s->n_broken == 3 && s->n_broken_total == 3 && list[0] >= 0 && list[1] >= 0,
              "broken list capacity at prepare: %d, %d broken", st, s->n_broken);
    }
    world_free(&w);
    CHECK(lattice_world(&w, DEM_FCC3D, 1, 1, 1, 0, 64) == DEM_OK, "cell");
    {
        int list[2] = {-1, -1};
        CHECK(dem_bonds_init3d(s) == DEM_OK, "bonds");
        s->broken_list = list; s->broken_cap = 2;
        s->p.x[0] = (dem_real)-0.01; s->p.y[0] = (dem_real)-0.01; s->p.z[0] = (dem_real)-0.01;
        CHECK(dem_prepare3d(s) == DEM_OK && s->n_broken == 0, "prepared intact");
        s->prm.bond_tensile_strength = 1e-3; /* sphere 0's three stretched bonds break in the step */
        st = dem_step3d(s, 1e-3);
        CHECK(st == DEM_ERR_CAPACITY && s->n_broken == 3 && s->n_broken_total == 3 && list[0] >= 0 && list[1] >= 0,
              "broken list capacity in a step: %d, %d broken", st, s->n_broken);
    }
    world_free(&w);
    /* a contact list changed by hand is refused where a rebuild would index it */
    world_alloc(&w, 2, 0, 0, 8);
    set_sphere(&w, 0, 0, 0, 0, 1, 1); set_sphere(&w, 1, 2.05, 0, 0, 1, 1);
    s->p.vx[0] = (dem_real)0.9; s->prm.skin = 0.1;
    CHECK(dem_prepare3d(s) == DEM_OK && s->c.n == 1, "pair listed");
    s->c.i[0] = 1000;
    st = dem_step3d(s, 0.03); /* the entry is skipped (and said) in the contact pass */
    CHECK(st == DEM_ERR_NOT_PREPARED, "hand-changed list in the forces: %d", st);
    {
        dem_real x0 = s->p.x[0];
        st = dem_step3d(s, 0.03); /* 0.054 from the last rebuild > skin / 2: a rebuild */
        CHECK(st == DEM_ERR_NOT_PREPARED && s->p.x[0] == x0, "hand-changed list at a rebuild: %d", st);
    }
    world_free(&w);
    /* non-finite forces are never OK: an overflowing stiffness */
    world_alloc(&w, 2, 0, 0, 8);
    set_sphere(&w, 0, 0, 0, 0, 1, 1); set_sphere(&w, 1, 1.5, 0, 0, 1, 1);
    {
        dem_real fext[2] = {(dem_real)1e308, 0};
        s->p.fx_ext = fext;
        s->prm.gravity_x = 1e308; /* m g + f_ext overflows */
        st = dem_prepare3d(s);
        CHECK(st == DEM_ERR_NON_FINITE, "overflowing force: %d", st);
    }
    CHECK(dem_step3d(s, 1e-3) == DEM_ERR_NOT_PREPARED, "and the system is not prepared");
    world_free(&w);
    /* invalid views */
    CHECK(dem_check3d(NULL, &where) == DEM_ERR_INVALID_ARGUMENT && dem_prepare3d(NULL) == DEM_ERR_INVALID_ARGUMENT &&
          dem_step3d(NULL, 1) == DEM_ERR_INVALID_ARGUMENT && dem_get_stats3d(NULL, &sts) == DEM_ERR_INVALID_ARGUMENT,
          "NULL system");
    {
        dem_system3d e = dem_default_system3d();
        e.p.n = -1;
        CHECK(dem_work_bytes3d(&e) == 0 && dem_check3d(&e, &where) == DEM_ERR_INVALID_ARGUMENT, "negative count");
        e.p.n = 5;
        CHECK(dem_check3d(&e, &where) == DEM_ERR_INVALID_ARGUMENT, "missing arrays");
    }
}

int main(void) {
    RUN(test_lattices);
    RUN(test_core);
    RUN(test_elastic_constants);
    RUN(test_conservation);
    RUN(test_bond_breaking);
    RUN(test_objectivity);
    RUN(test_coulomb_sliding);
    RUN(test_friction_angular_momentum);
    RUN(test_contact_history_turns);
    RUN(test_walls);
    RUN(test_damping);
    RUN(test_grid);
    RUN(test_gengeo3d);
    RUN(test_extremes);
    return check_summary();
}
