/* test_packings.c - random packings that are not lattices: the 3D geometry files, dem.h's
   sphere packer, and the plane-sheet test of examples/cells_scene.h with the Laguerre
   conductances of coaldiff.h.

   References, all independent of the code under test:
     - Crank's plane sheet: the steady state of a sheet held at C1 and C2 is linear, its
       flux D_m (C1 - C2) / l per unit section; the half time is tau_1/2 l^2 / D_m with
       tau_1/2 the root of eq. 6 = 1/2 (cd_sheet_half_tau, itself checked against GSL's
       Brent root in test_coaldiff);
     - the packer's state: overlaps, net forces and wall contacts recomputed here from
       the positions and radii alone;
     - the geometry reader: files written here and read back bit for bit, and the shipped
       GenGeo 3D files' particle counts from their own count lines.
   The packings: examples/data (dem2d_r2_t10, _t20: dem_random_pack, 10 and 20 mean
   diameters thick; gengeo*: GenGeo's InsertGenerator2D and 3D) and spheres made here by
   dem_random_pack3d. */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coaldiff.h"
#include "dem.h"
#include "examples/support/geometry.h"
#include "examples/support/progress.h"
#include "examples/cells_scene.h"
#include "check.h"

/* ---- helpers ------------------------------------------------------------------------ */

static char g_data[1024];

/* examples/data next to this file's folder, else relative to the working directory */
static const char *data_file(const char *name) {
    static char path[1400];
    const char *f = __FILE__, *slash = strrchr(f, '/');
    FILE *t;
    if (!g_data[0]) {
        if (slash) snprintf(g_data, sizeof g_data, "%.*s../examples/data/", (int)(slash - f + 1), f);
        snprintf(path, sizeof path, "%sdem2d_r2_t10.cdg", g_data);
        if (!slash || !(t = fopen(path, "rb"))) snprintf(g_data, sizeof g_data, "examples/data/");
        else fclose(t);
    }
    snprintf(path, sizeof path, "%s%s", g_data, name);
    return path;
}

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) { fprintf(stderr, "out of memory\n"); exit(2); }
    return p;
}

/* a dem_random_pack3d packing into p (radii in [1/ratio, 1]) */
static int make_spheres(int n, double ratio, unsigned long long seed, cs_packing *p, double box[6]) {
    dem_pack_spec sp = dem_default_pack_spec();
    size_t wb = dem_pack3d_work_bytes(n);
    void *w = xmalloc(wb);
    int st;
    cs_packing_alloc(p, 3, n, 0);
    sp.n = n; sp.r_min = 1 / ratio; sp.r_max = 1; sp.seed = seed;
    st = dem_random_pack3d(&sp, p->x, p->y, p->z, p->r, w, wb, box);
    free(w);
    if (st == DEM_OK) cs_packing_box(p);
    return st;
}

/* ---- the 3D geometry files ------------------------------------------------------------ */

static void test_geometry3d(void) {
    double x[3] = {0.5, 1.25, -2}, y[3] = {0, 3, 1e-300}, z[3] = {1.0 / 3, -7, 2.5e10}, r[3] = {0.5, 0.125, 1};
    double ox[4], oy[4], oz[4], orad[4];
    int tag[3] = {1, 2, 3}, bi[1] = {0}, bj[1] = {2}, otag[4], obi[2], obj[2], k, st;
    sup_geometry_work work[8];
    sup_geometry_out o;
    sup_geometry_error e;
    sup_geometry g;
    char *mem = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&mem, &len);
    CHECK(f && sup_geometry_write3_fp(f, 3, x, y, z, r, tag, 1, bi, bj, NULL) == 0, "write3");
    fclose(f);
    memset(&o, 0, sizeof o);
    o.x = ox; o.y = oy; o.radius = orad; o.tag = otag; o.cap_p = 4;
    o.bi = obi; o.bj = obj; o.cap_b = 2; o.work = work; o.cap_work = 8;
    st = sup_geometry_read(mem, len, &o, &e); /* z not asked for: 2D only */
    CHECK(st == SUP_GEOMETRY_EUNSUPPORTED && e.line == 2 && strstr(e.msg, "3D"), "a 2D read refuses 3D: %d %s", st, e.msg);
    o.z = oz;
    st = sup_geometry_read(mem, len, &o, &e);
    CHECK(st == SUP_GEOMETRY_OK && o.dim == 3 && o.np == 3 && o.nb == 1, "3D read: %s", e.msg);
    for (k = 0; st == SUP_GEOMETRY_OK && k < 3; ++k)
        CHECK(ox[k] == x[k] && oy[k] == y[k] && oz[k] == z[k] && orad[k] == r[k] && otag[k] == tag[k],
              "3D round trip, particle %d", k);
    free(mem);
    {   /* a 2D file through the 3D reader: z = 0, dim 2 */
        const char *t2 = "coaldiff-geometry 1\ndimension 2\nparticles 1\n1 2 0.5 7\nbonds 0\n";
        oz[0] = 99;
        st = sup_geometry_read(t2, strlen(t2), &o, &e);
        CHECK(st == SUP_GEOMETRY_OK && o.dim == 2 && oz[0] == 0 && ox[0] == 1 && otag[0] == 7, "2D file, 3D reader: %s", e.msg);
    }
    {   /* malformed 3D lines name their line */
        static const char *bad[4] = {
            "coaldiff-geometry 1\ndimension 4\nparticles 0\nbonds 0\n",
            "coaldiff-geometry 1\ndimension 3\nparticles 1\n1 2 0.5\nbonds 0\n",
            "coaldiff-geometry 1\ndimension 3\nparticles 1\n1 2 3 -0.5\nbonds 0\n",
            "coaldiff-geometry 1\ndimension 3\nparticles 1\n1 2 nan 0.5\nbonds 0\n"};
        static const char *what[4] = {"dimension", "x y z radius", "radius must be > 0", "z must be"};
        static const long line[4] = {2, 4, 4, 4};
        for (k = 0; k < 4; ++k) {
            st = sup_geometry_read(bad[k], strlen(bad[k]), &o, &e);
            CHECK(st == SUP_GEOMETRY_EPARSE && e.line == line[k] && strstr(e.msg, what[k]), "bad 3D file %d: %d, %s", k,
                  st, e.msg);
        }
    }
    /* the shipped GenGeo 3D files: what their count lines say, inside their box */
    st = sup_geometry_load(data_file("gengeo3d_r2.geo"), &g, &e);
    CHECK(st == SUP_GEOMETRY_EUNSUPPORTED, "sup_geometry_load refuses a 3D .geo: %d", st);
    sup_geometry_free(&g);
    for (k = 0; k < 2; ++k) {
        const char *name = k ? "gengeo3d_r4.geo" : "gengeo3d_r2.geo";
        FILE *t = fopen(data_file(name), "rb");
        char line_buf[256];
        int count = -1, i, inside = 1, lineno = 0;
        while (t && fgets(line_buf, sizeof line_buf, t) && ++lineno < 7) {}
        if (t && sscanf(line_buf, "%d", &count) != 1) count = -1;
        if (t) fclose(t);
        st = sup_geometry_load_any(data_file(name), &g, &e);
        CHECK(st == SUP_GEOMETRY_OK && g.dim == 3 && g.np == count && count > 1000, "%s: %d particles (count line %d): %s",
              name, g.np, count, e.msg);
        for (i = 0; st == SUP_GEOMETRY_OK && i < g.np; ++i)
            inside &= g.z[i] - g.radius[i] > -1e-6 && g.z[i] + g.radius[i] < (k ? 6 : 10) + 1e-6;
        CHECK(inside, "%s: every sphere inside its generation box in z", name);
        sup_geometry_free(&g);
    }
}

/* ---- dem_random_pack3d ---------------------------------------------------------------- */

static void test_pack3d(void) {
    cs_packing p, q;
    double box[6], box2[6], vol = 0, sum_ov = 0, max_ov = 0, fmax = 0, *f;
    long contacts = 0;
    int n = 400, i, j, c, st, same = 1, rattlers = 0, *z;
    st = make_spheres(n, 2, 11, &p, box);
    CHECK(st == DEM_OK, "dem_random_pack3d: %s", dem_status_message(st));
    if (st != DEM_OK) return;
    f = (double *)xmalloc(sizeof(double) * 3 * (size_t)n);
    z = (int *)xmalloc(sizeof(int) * (size_t)n);
    memset(f, 0, sizeof(double) * 3 * (size_t)n);
    memset(z, 0, sizeof(int) * (size_t)n);
    for (i = 0; i < n; ++i) { /* every pair, brute force, and the six walls */
        double pi3[3] = {p.x[i], p.y[i], p.z[i]};
        vol += 4.0 / 3 * 3.14159265358979323846 * p.r[i] * p.r[i] * p.r[i];
        CHECK(p.r[i] >= 0.5 && p.r[i] <= 1, "radius %d in [r_min, r_max]", i);
        for (j = i + 1; j < n; ++j) {
            double e[3] = {p.x[j] - p.x[i], p.y[j] - p.y[i], p.z[j] - p.z[i]}, d = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            double ov = p.r[i] + p.r[j] - d;
            if (ov <= 0) continue;
            for (c = 0; c < 3; ++c) { f[3 * i + c] -= ov * e[c] / d; f[3 * j + c] += ov * e[c] / d; }
            sum_ov += ov; ++contacts; z[i]++; z[j]++;
            if (ov > max_ov) max_ov = ov;
        }
        for (c = 0; c < 3; ++c) {
            double lo = p.r[i] - (pi3[c] - box[c]), hi = pi3[c] + p.r[i] - box[3 + c];
            if (lo > 0) { f[3 * i + c] += lo; sum_ov += lo; ++contacts; z[i]++; if (lo > max_ov) max_ov = lo; }
            if (hi > 0) { f[3 * i + c] -= hi; sum_ov += hi; ++contacts; z[i]++; if (hi > max_ov) max_ov = hi; }
        }
    }
    for (i = 0; i < n; ++i) {
        double g = sqrt(f[3 * i] * f[3 * i] + f[3 * i + 1] * f[3 * i + 1] + f[3 * i + 2] * f[3 * i + 2]);
        if (g > fmax) fmax = g;
        rattlers += z[i] == 0;
    }
    vol /= (box[3] - box[0]) * (box[4] - box[1]) * (box[5] - box[2]);
    printf("  pack3d 400 spheres 1:2: fraction %.4f, mean overlap %.3e r_mean, largest %.3e, largest net force %.2e"
           " of the target contact force, %d rattlers, coordination %.2f\n", vol, sum_ov / contacts / 0.75,
           max_ov / 0.75, fmax / 0.75e-3, rattlers, 2.0 * contacts / (n - rattlers));
    CHECK(fabs(sum_ov / contacts / 0.75e-3 - 1) < 0.3, "mean overlap %.3e of r_mean, documented 1e-3", sum_ov / contacts / 0.75);
    CHECK(max_ov < 0.03 * 0.75, "largest overlap %.3e", max_ov);
    CHECK(fmax <= 0.02 * 0.75e-3 * 1.0001, "force balance: largest net force %.3e, documented 2%% of 1e-3 r_mean", fmax);
    CHECK(vol > 0.5 && vol < 0.66, "volume fraction %.4f of a jammed packing in a box", vol);
    CHECK(2.0 * contacts / (n - rattlers) >= 5.5, "coordination %.3f near the isostatic 6", 2.0 * contacts / (n - rattlers));
    st = make_spheres(n, 2, 11, &q, box2);
    for (i = 0; st == DEM_OK && i < n; ++i) same &= p.x[i] == q.x[i] && p.y[i] == q.y[i] && p.z[i] == q.z[i] && p.r[i] == q.r[i];
    CHECK(st == DEM_OK && same && memcmp(box, box2, sizeof box) == 0, "the same seed, the same packing bit for bit");
    cs_packing_free(&q);
    cs_packing_free(&p);
    free(f); free(z);
    {   /* statuses */
        dem_pack_spec sp = dem_default_pack_spec();
        double x[4], y[4], zz[4], r[4], b[6];
        size_t wb = dem_pack3d_work_bytes(4);
        void *w = xmalloc(wb + 8);
        sp.n = 4;
        CHECK(dem_random_pack3d(&sp, x, y, zz, r, w, wb - 1, b) == DEM_ERR_WORK_SIZE, "short work block");
        CHECK(dem_random_pack3d(&sp, x, y, zz, r, (char *)w + 1, wb, b) == DEM_ERR_INVALID_ARGUMENT, "misaligned work");
        CHECK(dem_random_pack3d(&sp, x, y, NULL, r, w, wb, b) == DEM_ERR_INVALID_ARGUMENT, "NULL z");
        sp.r_min = 2;
        CHECK(dem_random_pack3d(&sp, x, y, zz, r, w, wb, b) == DEM_ERR_INVALID_ARGUMENT, "r_min > r_max");
        sp.r_min = 0.5; sp.n = 0;
        CHECK(dem_random_pack3d(&sp, x, y, zz, r, w, wb, b) == DEM_ERR_INVALID_ARGUMENT, "no spheres");
        CHECK(dem_pack3d_work_bytes(0) == 0 && dem_pack3d_work_bytes(INT_MAX) == 0, "work bytes of invalid counts");
        sp.n = 1;
        CHECK(dem_random_pack3d(&sp, x, y, zz, r, w, wb, b) == DEM_OK && x[0] > b[0] && x[0] < b[3], "one sphere");
        free(w);
    }
}

/* ---- the sheet test: steady flux and half time against Crank ------------------------------ */

/* D_m by the steady flux and the half time along every axis, Laguerre conductances;
   returns the largest half-time error. */
static double sheet_checks(const char *name, const cs_packing *p, double half_tol) {
    cs_cells c;
    int axis, st, *ci = NULL, *cj = NULL, nc = 0;
    double worst = 0;
    st = cs_cells_build(p, NULL, NULL, 0, NULL, &c);
    CHECK(st == CD_OK, "%s: cells %s", name, cd_status_message(st));
    if (st == CD_OK) cs_contacts(p, &c, 1e-3, &ci, &cj, &nc);
    for (axis = 0; st == CD_OK && axis < p->dim; ++axis) {
        cs_sheet r, u;
        double D = 0.37; /* any target */
        st = cs_sheet_run(p, &c, axis, CS_LAGUERRE, D, nc, ci, cj, CD_RKL2, 0, &r);
        CHECK(st == CD_OK, "%s: sheet %s", name, cd_status_message(st));
        if (st != CD_OK) break;
        CHECK(fabs(r.D_flux / D - 1) < 1e-13, "%s %c: steady flux D_m %.17g against %.17g (CG to %.0e)", name, "xyz"[axis],
              r.D_flux, D, r.cg_tol);
        CHECK(fabs(r.flux_lo - r.flux_hi) < 1e-12 * r.flux_lo, "%s %c: flux in %.17g, out %.17g", name, "xyz"[axis],
              r.flux_lo, r.flux_hi);
        CHECK(fabs(r.D_half / D - 1) < half_tol, "%s %c: half time D_m %.6f, %+.3f%% (tolerance %.1f%%)", name, "xyz"[axis],
              r.D_half, 100 * (r.D_half / D - 1), 100 * half_tol);
        if (fabs(r.D_half / D - 1) > worst) worst = fabs(r.D_half / D - 1);
        st = cs_sheet_run(p, &c, axis, CS_UNIFORM, D, nc, ci, cj, CD_RKL2, 0, &u);
        CHECK(st == CD_OK && u.D_flux < 0.8 * D, "%s %c: the uniform rule's steady flux %.4f is far below D_m (z < 6)", name,
              "xyz"[axis], u.D_flux / D);
        printf("  %-14s %c: steady flux %+.1e, half time %+.3f%% (uniform rule: %+.1f%%, %+.1f%%)\n", name, "xyz"[axis],
               r.D_flux / D - 1, 100 * (r.D_half / D - 1), 100 * (u.D_flux / D - 1), 100 * (u.D_half / D - 1));
    }
    free(ci); free(cj);
    cs_cells_free(&c);
    return worst;
}

static void test_sheet2d(void) {
    static const char *files[4] = {"dem2d_r2_t10.cdg", "dem2d_r2_t20.cdg", "gengeo2d_r2.geo", "gengeo2d_r4.geo"};
    static const double tol[4] = {0.05, 0.015, 0.01, 0.01};
    double e[4] = {0, 0, 0, 0};
    int k;
    for (k = 0; k < 4; ++k) {
        cs_packing p;
        char msg[1500];
        if (cs_packing_load(data_file(files[k]), &p, msg, sizeof msg) != 0) { CHECK(0, "%s", msg); continue; }
        e[k] = sheet_checks(files[k], &p, tol[k]);
        cs_packing_free(&p);
    }
    /* second order: doubling the thickness divides the error by about 4 (3 at least) */
    CHECK(e[1] < e[0] / 3, "half-time error %.3e at 10 d, %.3e at 20 d: faster than first order", e[0], e[1]);
}

static void test_sheet3d(void) {
    cs_packing p;
    double box[6];
    char msg[1500];
    int st = make_spheres(1000, 2, 5, &p, box);
    CHECK(st == DEM_OK, "pack3d: %s", dem_status_message(st));
    if (st == DEM_OK) sheet_checks("pack3d_1000", &p, 0.05);
    cs_packing_free(&p);
    if (cs_packing_load(data_file("gengeo3d_r4.geo"), &p, msg, sizeof msg) != 0) { CHECK(0, "%s", msg); return; }
    sheet_checks("gengeo3d_r4", &p, 0.06);
    cs_packing_free(&p);
}

/* ---- the regular lattices: closed forms -------------------------------------------------- */

/* Radius-1 particles on a lattice of L layers per axis (site (i, j, k) times the spacing):
   square, sc: all sites, spacing 2; hex: x = 2 i + (j odd), y = sqrt(3) j; fcc: i + j + k
   even, spacing sqrt 2; bcc: all even or all odd, spacing 2 / sqrt 3. */
static void lattice(const char *kind, int L, cs_packing *p) {
    int dim = kind[0] == 's' && kind[1] == 'q' ? 2 : kind[0] == 'h' ? 2 : 3, pass, i, j, k, n = 0;
    double u = !strcmp(kind, "fcc") ? sqrt(2.0) : !strcmp(kind, "bcc") ? 2 / sqrt(3.0) : 2;
    for (pass = 0; pass < 2; ++pass) {
        if (pass) cs_packing_alloc(p, dim, n, 0);
        n = 0;
        for (i = 0; i < L; ++i)
            for (j = 0; j < L; ++j)
                for (k = 0; k < (dim == 3 ? L : 1); ++k) {
                    if (!strcmp(kind, "fcc") && (i + j + k) % 2) continue;
                    if (!strcmp(kind, "bcc") && !((i % 2 == 0 && j % 2 == 0 && k % 2 == 0) || (i % 2 && j % 2 && k % 2)))
                        continue;
                    if (pass) {
                        p->x[n] = kind[0] == 'h' ? 2 * i + (j % 2) : u * i;
                        p->y[n] = kind[0] == 'h' ? sqrt(3.0) * j : u * j;
                        p->z[n] = dim == 3 ? u * k : 0;
                        p->r[n] = 1;
                    }
                    ++n;
                }
    }
    cs_packing_box(p);
}

/* The N-cell sheet with half-cells at both faces (the square / simple cubic lattice along
   an axis, spacing h): the modes sin(k pi (i - 1/2) / N) at rates 4 D / h^2
   sin^2(k pi / 2N) give M_t/M_inf; its half time by bisection, as D_m = tau_1/2 (N h)^2 / t. */
static double ghost_series_D(int N, double h, double D) {
    double lo = 0, hi = 1, l = N * h;
    int it, k, i;
    for (it = 0; it < 60; ++it) {
        double t = 0.5 * (lo + hi) * l * l / D, M = 1;
        for (k = 1; k <= N; ++k) {
            double S = 0, S2 = 0, s = sin(k * 3.14159265358979323846 / (2.0 * N));
            for (i = 1; i <= N; ++i) {
                double v = sin(k * 3.14159265358979323846 * (i - 0.5) / N);
                S += v; S2 += v * v;
            }
            M -= S * S / (S2 * N) * exp(-4 * D / (h * h) * s * s * t);
        }
        if (M < 0.5) lo = 0.5 * (lo + hi); else hi = 0.5 * (lo + hi);
    }
    return cd_sheet_half_tau() / (0.5 * (lo + hi)) * D; /* t = tau l^2 / D */
}

/* Laguerre: the steady flux is D_m to round-off on every lattice and axis; square and sc:
   the half time is the N-cell series' (to the 200 RKL2 steps' time error), and the uniform
   rule's steady flux its closed form N D / (1 + (N - 1) sqrt 3), N D / (1 + 2 sqrt 2 (N - 1)). */
static void test_lattices(void) {
    static const char *const kinds[5] = {"square", "hex", "sc", "fcc", "bcc"};
    static const int L[5] = {12, 12, 6, 8, 8};
    int k, ax, st;
    for (k = 0; k < 5; ++k) {
        cs_packing p;
        cs_cells c;
        int *ci = NULL, *cj = NULL, nc = 0;
        double D = 0.37, N = L[k];
        lattice(kinds[k], L[k], &p);
        st = cs_cells_build(&p, NULL, NULL, 0, NULL, &c);
        CHECK(st == CD_OK, "%s: cells %s", kinds[k], cd_status_message(st));
        if (st == CD_OK) cs_contacts(&p, &c, 1e-3, &ci, &cj, &nc);
        for (ax = 0; st == CD_OK && ax < p.dim; ++ax) {
            cs_sheet r, u;
            st = cs_sheet_run(&p, &c, ax, CS_LAGUERRE, D, nc, ci, cj, CD_RKL2, 0, &r);
            CHECK(st == CD_OK && fabs(r.D_flux / D - 1) < 1e-13, "%s %c: Laguerre steady flux %.17g, D_m %g", kinds[k],
                  "xyz"[ax], r.D_flux, D);
            if (kinds[k][0] != 's') continue;
            {
                double g = ghost_series_D(L[k], 2, D);
                double cf = p.dim == 2 ? N * D / (1 + (N - 1) * sqrt(3.0)) : N * D / (1 + 2 * sqrt(2.0) * (N - 1));
                CHECK(fabs(r.D_half / g - 1) < 2e-5, "%s %c: half time D_m %.8f, the %d-cell series %.8f", kinds[k],
                      "xyz"[ax], r.D_half, L[k], g);
                st = cs_sheet_run(&p, &c, ax, CS_UNIFORM, D, nc, ci, cj, CD_RKL2, 0, &u);
                CHECK(st == CD_OK && fabs(u.D_flux / cf - 1) < 1e-13, "%s %c: uniform steady flux %.17g, closed form %.17g",
                      kinds[k], "xyz"[ax], u.D_flux, cf);
                if (ax == 0)
                    printf("  %-6s L = %d: half time %+.1e from the series (Crank %+.2f%%), uniform flux %+.1e from %.6f D\n",
                           kinds[k], L[k], r.D_half / g - 1, 100 * (g / D - 1), u.D_flux / cf - 1, cf / D);
            }
        }
        free(ci); free(cj);
        cs_cells_free(&c);
        cs_packing_free(&p);
    }
}

int main(void) {
    RUN(test_geometry3d);
    RUN(test_pack3d);
    RUN(test_sheet2d);
    RUN(test_sheet3d);
    RUN(test_lattices);
    return check_summary();
}
