/* voro_cells.c - the driver of bench/peers/voro_cells.sh: writes random polydisperse
   sets for voro++ and compares coaldiff.h's Laguerre cells with voro++'s radical
   tessellation of the same set.

     voro_cells gen3d N PHI RATIO SEED FILE     N spheres (RSA, radii uniform in
                                                [1/RATIO, 1]) in a cube sized for the
                                                packing fraction PHI; prints the side
     voro_cells gen2d N PHI RATIO SEED FILE     N disks in a square slab 0 < z < 1, all
                                                at z = 1/2 (a 2D set as voro++ sees it)
     voro_cells compare DIM L FILE VOROFILE [ZTHICK]
                                                our cells (dim 2 or 3) of FILE in the box
                                                [0, L]^dim against voro++'s output
                                                VOROFILE ("%i %v %s %n %f", -o order)

   For the slab, voro++'s volumes are our areas x 1 and its side faces our edge lengths
   x 1; its two z walls each carry the cell's area. voro++ prints 6 significant digits,
   so the comparison is made in units of that resolution too (|diff| / (5e-7 x 10^e),
   10^e the printed value's decade): 1 means "as equal as the print allows". */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "coaldiff.h"
#define TEST_PI 3.14159265358979323846

static unsigned long long rng;
static double urand(void) { /* splitmix64 */
    unsigned long long z = (rng += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return (double)((z ^ (z >> 31)) >> 11) / 9007199254740992.0;
}

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) { fprintf(stderr, "voro_cells: out of memory\n"); exit(2); }
    return p;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* RSA with an O(n^2) test: n up to a few thousand */
static int gen(int dim, int n, double phi, double ratio, const char *file) {
    double rmin = 1 / ratio, rmax = 1, vmean, L, *x, *y, *z, *r;
    int placed = 0, c;
    long tries = 0;
    FILE *f;
    vmean = dim == 2 ? TEST_PI * (rmax * rmax * rmax - rmin * rmin * rmin) / (3 * (rmax - rmin))
                     : TEST_PI * (pow(rmax, 4) - pow(rmin, 4)) / (3 * (rmax - rmin));
    L = pow(n * vmean / phi, 1.0 / dim);
    x = xmalloc(sizeof(double) * (size_t)n); y = xmalloc(sizeof(double) * (size_t)n);
    z = xmalloc(sizeof(double) * (size_t)n); r = xmalloc(sizeof(double) * (size_t)n);
    while (placed < n) {
        double p[3] = {0, 0, 0.5}, rr = rmin + (rmax - rmin) * urand();
        int j, ok = 1;
        if (++tries > 1000L * n) { fprintf(stderr, "voro_cells: jammed at %d\n", placed); return 1; }
        for (c = 0; c < dim; ++c) p[c] = rr + (L - 2 * rr) * urand();
        for (j = 0; j < placed && ok; ++j) {
            double ex = p[0] - x[j], ey = p[1] - y[j], ez = dim == 3 ? p[2] - z[j] : 0;
            ok = ex * ex + ey * ey + ez * ez >= (rr + r[j]) * (rr + r[j]);
        }
        if (!ok) continue;
        x[placed] = p[0]; y[placed] = p[1]; z[placed] = p[2]; r[placed] = rr;
        ++placed;
    }
    f = fopen(file, "w");
    if (!f) { perror(file); return 1; }
    for (c = 0; c < n; ++c) fprintf(f, "%d %.17g %.17g %.17g %.17g\n", c, x[c], y[c], z[c], r[c]);
    fclose(f);
    printf("%.17g\n", L);
    return 0;
}

/* |a - b| in units of the 6-digit print resolution of b */
static double ulp6(double a, double b) {
    double m = fabs(b) > 0 ? fabs(b) : fabs(a), res;
    if (m == 0) return 0;
    res = 5e-7 * pow(10, floor(log10(m)) + 1);
    return fabs(a - b) / res;
}

static int compare(int dim, double L, const char *file, const char *vfile) {
    int n = 0, cap = 1024, i, np = 0, c, st, *pi, *pj, *first, *nbr, nface = 0, missing = 0;
    double *x = NULL, *y = NULL, *z = NULL, *r = NULL, rc, t0, t_ours;
    double vol_rel = 0, vol_ulp = 0, face_rel = 0, face_ulp = 0, mean_face = 0, face_abs = 0;
    long where;
    size_t pb, wb;
    void *pw, *w;
    FILE *f = fopen(file, "r");
    cd_cells_spec s;
    cd_cells_out o;
    if (!f) { perror(file); return 1; }
    x = xmalloc(sizeof(double) * (size_t)cap); y = xmalloc(sizeof(double) * (size_t)cap);
    z = xmalloc(sizeof(double) * (size_t)cap); r = xmalloc(sizeof(double) * (size_t)cap);
    for (;;) {
        int id;
        if (n == cap) {
            cap *= 2;
            x = realloc(x, sizeof(double) * (size_t)cap); y = realloc(y, sizeof(double) * (size_t)cap);
            z = realloc(z, sizeof(double) * (size_t)cap); r = realloc(r, sizeof(double) * (size_t)cap);
        }
        if (fscanf(f, "%d %lf %lf %lf %lf", &id, x + n, y + n, z + n, r + n) != 5) break;
        ++n;
    }
    fclose(f);
    pb = cd_cells_pairs_work_bytes(n);
    pw = xmalloc(pb);
    for (rc = 4; ; rc *= 1.25) { /* the smallest rc of 4 x 1.25^k that proves every cell */
        t0 = now();
        cd_cells_pairs(dim, n, x, y, z, rc, 0, NULL, NULL, &np, pw, pb);
        pi = xmalloc(sizeof(int) * (size_t)np); pj = xmalloc(sizeof(int) * (size_t)np);
        cd_cells_pairs(dim, n, x, y, z, rc, np, pi, pj, &np, pw, pb);
        s = cd_default_cells_spec();
        s.dim = dim; s.n = n; s.x = x; s.y = y; s.z = dim == 3 ? z : NULL; s.r = r;
        s.npairs = np; s.pi = pi; s.pj = pj; s.rc = rc;
        for (c = 0; c < dim; ++c) { s.lo[c] = 0; s.hi[c] = L; }
        o = cd_default_cells_out();
        o.measure = xmalloc(sizeof(double) * (size_t)n);
        o.face = xmalloc(sizeof(double) * (size_t)np);
        o.bf_cap = 2 * dim * n;
        o.bf_particle = xmalloc(sizeof(int) * (size_t)o.bf_cap); o.bf_plane = xmalloc(sizeof(int) * (size_t)o.bf_cap);
        o.bf_face = xmalloc(sizeof(double) * (size_t)o.bf_cap); o.bf_h = xmalloc(sizeof(double) * (size_t)o.bf_cap);
        wb = cd_cells_work_bytes(&s, &o);
        w = xmalloc(wb);
        st = cd_cells_compute(&s, &o, w, wb, &where);
        t_ours = now() - t0;
        free(w);
        if (st == CD_OK) break;
        if (st != CD_ERR_CELL_INCOMPLETE) { fprintf(stderr, "voro_cells: %s\n", cd_status_message(st)); return 1; }
        free(pi); free(pj); free(o.measure); free(o.face);
        free(o.bf_particle); free(o.bf_plane); free(o.bf_face); free(o.bf_h);
    }
    /* pairs per particle, for the face look-up */
    first = xmalloc(sizeof(int) * (size_t)(n + 1));
    nbr = xmalloc(sizeof(int) * (size_t)(2 * np + 1));
    memset(first, 0, sizeof(int) * (size_t)(n + 1));
    for (i = 0; i < np; ++i) { first[pi[i] + 1]++; first[pj[i] + 1]++; }
    for (i = 0; i < n; ++i) first[i + 1] += first[i];
    {
        int *fill = xmalloc(sizeof(int) * (size_t)n);
        memcpy(fill, first, sizeof(int) * (size_t)n);
        for (i = 0; i < np; ++i) { nbr[fill[pi[i]]++] = i; nbr[fill[pj[i]]++] = i; }
        free(fill);
    }
    for (i = 0; i < np; ++i) mean_face += o.face[i];
    mean_face /= np;
    f = fopen(vfile, "r");
    if (!f) { perror(vfile); return 1; }
    for (;;) { /* "%i %v %s %n %f" */
        int id, ns, k, ids[512], q, t;
        double v, ar[512], ours_v;
        if (fscanf(f, "%d %lf %d", &id, &v, &ns) != 3) break;
        if (ns > 512 || id < 0 || id >= n) { fprintf(stderr, "voro_cells: bad line for %d\n", id); return 1; }
        for (k = 0; k < ns; ++k) if (fscanf(f, "%d", ids + k) != 1) return 1;
        for (k = 0; k < ns; ++k) if (fscanf(f, "%lf", ar + k) != 1) return 1;
        ours_v = o.measure[id];
        if (fabs(ours_v - v) / v > vol_rel) vol_rel = fabs(ours_v - v) / v;
        if (ulp6(ours_v, v) > vol_ulp) vol_ulp = ulp6(ours_v, v);
        for (k = 0; k < ns; ++k) {
            double ours = -1;
            int wall = ids[k] < 0 ? -1 - ids[k] : -1;
            if (wall >= 0) {
                if (dim == 2 && wall >= 4) ours = o.measure[id]; /* the slab's z walls */
                else
                    for (t = 0, ours = 0; t < o.n_bfaces; ++t)
                        if (o.bf_particle[t] == id && o.bf_plane[t] == wall) ours = o.bf_face[t];
            } else
                for (q = first[id]; q < first[id + 1]; ++q)
                    if (pi[nbr[q]] + pj[nbr[q]] - id == ids[k]) ours = o.face[nbr[q]];
            if (ours < 0) { ++missing; continue; }
            ++nface;
            if (fabs(ours - ar[k]) > face_abs) face_abs = fabs(ours - ar[k]);
            if (ar[k] > 1e-3 * mean_face && fabs(ours - ar[k]) / ar[k] > face_rel) face_rel = fabs(ours - ar[k]) / ar[k];
            if (ulp6(ours, ar[k]) > face_ulp) face_ulp = ulp6(ours, ar[k]);
        }
    }
    fclose(f);
    printf("n %d dim %d rc %.3g: volumes: max rel diff %.2e (%.2f print units); faces (%d): max rel diff %.2e "
           "(faces > 1e-3 mean), max |diff| %.2e (mean face %.3g, %.2f print units); %d voro++ faces not found; "
           "ours %.3f s (pairs counted and listed, cells, at that rc)\n",
           n, dim, rc, vol_rel, vol_ulp, nface, face_rel, face_abs, mean_face, face_ulp, missing, t_ours);
    return vol_ulp <= 1.0001 && face_ulp <= 1.0001 && missing == 0 ? 0 : 3;
}

int main(int argc, char **argv) {
    if (argc >= 7 && (strcmp(argv[1], "gen3d") == 0 || strcmp(argv[1], "gen2d") == 0)) {
        rng = strtoull(argv[5], NULL, 10);
        return gen(argv[1][3] == '3' ? 3 : 2, atoi(argv[2]), atof(argv[3]), atof(argv[4]), argv[6]);
    }
    if (argc >= 6 && strcmp(argv[1], "compare") == 0)
        return compare(atoi(argv[2]), atof(argv[3]), argv[4], argv[5]);
    fprintf(stderr, "usage: voro_cells gen3d|gen2d N PHI RATIO SEED FILE | compare DIM L FILE VOROFILE\n");
    return 2;
}
