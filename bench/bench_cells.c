/* bench_cells.c - time per particle of coaldiff.h's Laguerre cells: the candidate pairs
   (cd_cells_pairs) and the cells with their faces (cd_cells_compute), for random
   polydisperse packings of disks and spheres, and how flat that cost is with size.

     ./build/bench_cells [--big] [--2d | --3d] [--sorted] [--rc2 RC] [--rc3 RC]
       2D: 1e4, 1e5 disks (--big: also 1e6); 3D: 1e3, 1e4 spheres (--big: also 1e5);
       --sorted: the particles reordered along a grid first (a host that keeps them
       sorted); --rc2, --rc3: the candidate radius (default 7 and 6.5 r_max)

   THE PACKINGS: random sequential addition (grid-accelerated) of non-overlapping
   disks / spheres, radii uniform in [0.5, 1] (ratio 1:2), in a square / cube box sized
   for a packing fraction of 0.45 (2D) or 0.30 (3D); candidate radius from 7 r_max (2D)
   and 6.5 r_max (3D), grown by 10% until every cell is proven (random sequential
   addition leaves holes: the largest hole of the sample sets rc). Boundary faces on all
   walls. Work bytes per particle on the "# " lines.
   TIMING: this thread's CPU time (bench_util.h's bu_cpu_now: the machine's cores may be
   shared); each size 3 times (the first proven attempt is one of them), the median.
   LINES
     bench: cells_pairs_<2d|3d>_<n>       ns/particle   cd_cells_pairs
     bench: cells_compute_<2d|3d>_<n>     ns/particle   cd_cells_compute (cells, faces)
     bench: cells_<pairs|compute>_<2d|3d>_flatness  ratio  max / min over the sizes */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "coaldiff.h"

static unsigned long long rng = 88172645463325252ULL;
static double urand(void) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) { fprintf(stderr, "bench_cells: out of memory (%zu bytes)\n", n); exit(2); }
    return p;
}

/* RSA on a grid of cells of width 2 r_max: returns the box side. */
static double pack(int dim, int n, double *x, double *y, double *z, double *r, double phi) {
    double rmin = 0.5, rmax = 1.0, vmean, L, w;
    int nc, *head, *next, placed = 0, c;
    long tries = 0;
    vmean = dim == 2 ? 3.14159265358979 * (rmax * rmax * rmax - rmin * rmin * rmin) / (3 * (rmax - rmin))
                     : 4.0 / 3 * 3.14159265358979 * (pow(rmax, 4) - pow(rmin, 4)) / (4 * (rmax - rmin));
    L = pow(n * vmean / phi, 1.0 / dim);
    nc = (int)(L / (2 * rmax));
    if (nc < 1) nc = 1;
    w = L / nc;
    head = xmalloc(sizeof(int) * (size_t)(dim == 2 ? nc * nc : nc * nc * nc));
    next = xmalloc(sizeof(int) * (size_t)n);
    for (c = 0; c < (dim == 2 ? nc * nc : nc * nc * nc); ++c) head[c] = -1;
    while (placed < n) {
        double p[3] = {0, 0, 0}, rr = rmin + (rmax - rmin) * urand();
        int ix[3] = {0, 0, 0}, ok = 1, dx, dy, dz;
        if (++tries > 200L * n) { fprintf(stderr, "bench_cells: packing jammed at %d\n", placed); exit(2); }
        for (c = 0; c < dim; ++c) {
            p[c] = rr + (L - 2 * rr) * urand();
            ix[c] = (int)(p[c] / w);
            if (ix[c] >= nc) ix[c] = nc - 1;
        }
        for (dz = (dim == 3 ? -1 : 0); dz <= (dim == 3 ? 1 : 0) && ok; ++dz)
            for (dy = -1; dy <= 1 && ok; ++dy)
                for (dx = -1; dx <= 1 && ok; ++dx) {
                    int cx = ix[0] + dx, cy = ix[1] + dy, cz = ix[2] + dz, j;
                    if (cx < 0 || cy < 0 || cz < 0 || cx >= nc || cy >= nc || cz >= (dim == 3 ? nc : 1)) continue;
                    for (j = head[(cz * nc + cy) * nc + cx]; j >= 0 && ok; j = next[j]) {
                        double ex = x[j] - p[0], ey = y[j] - p[1], ez = z[j] - p[2];
                        if (ex * ex + ey * ey + ez * ez < (rr + r[j]) * (rr + r[j])) ok = 0;
                    }
                }
        if (!ok) continue;
        x[placed] = p[0]; y[placed] = p[1]; z[placed] = p[2]; r[placed] = rr;
        c = (ix[2] * nc + ix[1]) * nc + ix[0];
        next[placed] = head[c];
        head[c] = placed;
        ++placed;
    }
    free(head);
    free(next);
    return L;
}

/* Reorders the particles along a grid of cells ~2 wide, row by row (what a host
   that keeps its particles spatially sorted has). */
static void sort_spatially(int dim, int n, double *x, double *y, double *z, double *r, double L) {
    int nc = (int)(L / 2) + 1, c, i, *cnt = xmalloc(sizeof(int) * (size_t)(nc * nc * (dim == 3 ? nc : 1) + 1)), *key;
    double *t = xmalloc(sizeof(double) * (size_t)n * 4);
    int ncell = nc * nc * (dim == 3 ? nc : 1);
    key = xmalloc(sizeof(int) * (size_t)n);
    memset(cnt, 0, sizeof(int) * (size_t)(ncell + 1));
    for (i = 0; i < n; ++i) {
        int ix = (int)(x[i] / 2), iy = (int)(y[i] / 2), iz = dim == 3 ? (int)(z[i] / 2) : 0;
        key[i] = (iz * nc + iy) * nc + ix;
        cnt[key[i] + 1]++;
    }
    for (c = 0; c < ncell; ++c) cnt[c + 1] += cnt[c];
    for (i = 0; i < n; ++i) {
        int d = cnt[key[i]]++;
        t[4 * d] = x[i]; t[4 * d + 1] = y[i]; t[4 * d + 2] = z[i]; t[4 * d + 3] = r[i];
    }
    for (i = 0; i < n; ++i) { x[i] = t[4 * i]; y[i] = t[4 * i + 1]; z[i] = t[4 * i + 2]; r[i] = t[4 * i + 3]; }
    free(cnt); free(t); free(key);
}

static int sorted_input;
static double rc_opt[2];

/* Pairs and cells at rc, reps times: their times appended to tp[], tc[] from *k on
   (*k advanced); returns the status of the cells. */
static int attempt(int dim, int n, double *x, double *y, double *z, double *r, double L, double rc, int reps,
                   double *tp, double *tc, int *k, cd_cells_out *ores, int *np_out, size_t *wb_out) {
    int np = 0, *pi, *pj, st = CD_OK, c, rep;
    size_t pb = cd_cells_pairs_work_bytes(n), wb;
    void *pw = xmalloc(pb), *w;
    cd_cells_spec s;
    cd_cells_out o;
    long where;
    cd_cells_pairs(dim, n, x, y, z, rc, 0, NULL, NULL, &np, pw, pb);
    pi = xmalloc(sizeof(int) * (size_t)np);
    pj = xmalloc(sizeof(int) * (size_t)np);
    for (rep = 0; rep < reps; ++rep) {
        double t0 = bu_cpu_now();
        st = cd_cells_pairs(dim, n, x, y, z, rc, np, pi, pj, &np, pw, pb);
        tp[*k + rep] = bu_cpu_now() - t0;
    }
    if (st) { fprintf(stderr, "pairs: %s\n", cd_status_message(st)); exit(1); }
    s = cd_default_cells_spec();
    s.dim = dim; s.n = n; s.x = x; s.y = y; s.z = dim == 3 ? z : NULL; s.r = r;
    s.npairs = np; s.pi = pi; s.pj = pj; s.rc = rc;
    for (c = 0; c < 3; ++c) { s.lo[c] = 0; s.hi[c] = L; }
    o = cd_default_cells_out();
    o.measure = xmalloc(sizeof(double) * (size_t)n);
    o.face = xmalloc(sizeof(double) * (size_t)np);
    o.bf_cap = 2 * dim * n;
    o.bf_particle = xmalloc(sizeof(int) * (size_t)o.bf_cap);
    o.bf_plane = xmalloc(sizeof(int) * (size_t)o.bf_cap);
    o.bf_face = xmalloc(sizeof(double) * (size_t)o.bf_cap);
    o.bf_h = xmalloc(sizeof(double) * (size_t)o.bf_cap);
    wb = cd_cells_work_bytes(&s, &o);
    w = xmalloc(wb);
    memset(w, 0, wb); /* touch the pages outside the timing */
    for (rep = 0; rep < reps; ++rep) {
        double t2 = bu_cpu_now();
        st = cd_cells_compute(&s, &o, w, wb, &where);
        tc[*k + rep] = bu_cpu_now() - t2;
        if (st != CD_OK) break;
    }
    *k += reps;
    if (st != CD_OK && st != CD_ERR_CELL_INCOMPLETE) { fprintf(stderr, "cells: %s at %ld\n", cd_status_message(st), where); exit(1); }
    *ores = o;
    *np_out = np;
    *wb_out = wb;
    free(pi); free(pj); free(pw); free(w);
    free(o.measure); free(o.face); free(o.bf_particle); free(o.bf_plane); free(o.bf_face); free(o.bf_h);
    return st;
}

/* one size: its median ns per particle in pairs[] and compute[] */
static void run(int dim, int n, double *pairs, double *compute) {
    double *x = xmalloc(sizeof(double) * (size_t)n), *y = xmalloc(sizeof(double) * (size_t)n);
    double *z = xmalloc(sizeof(double) * (size_t)n), *r = xmalloc(sizeof(double) * (size_t)n);
    double L, rc = rc_opt[dim - 2] > 0 ? rc_opt[dim - 2] : dim == 2 ? 7.0 : 6.5, tp[3], tc[3];
    int np = 0, k = 0;
    size_t wb;
    cd_cells_out o;
    bu_stats sp, sc;
    memset(z, 0, sizeof(double) * (size_t)n);
    L = pack(dim, n, x, y, z, r, dim == 2 ? 0.45 : 0.30);
    if (sorted_input) sort_spatially(dim, n, x, y, z, r, L);
    /* the candidate radius: grown by 10% until every cell is proven; the proven
       attempt is the first of the three timings */
    while (k = 0, attempt(dim, n, x, y, z, r, L, rc, 1, tp, tc, &k, &o, &np, &wb) != CD_OK) rc *= 1.1;
    attempt(dim, n, x, y, z, r, L, rc, 2, tp, tc, &k, &o, &np, &wb);
    sp = bu_summary(tp, 3);
    sc = bu_summary(tc, 3);
    printf("# %dD n %d: box %.1f, rc %.2f, %.1f pairs per particle, tiling error %.1e, %d empty, max %d vertices / %d "
           "faces, mismatch %.1e, rc_needed (ball test) %.2f, work %.1f MB (%.0f B per particle); ns per particle, "
           "median (fastest..slowest of 3): pairs %.1f (%.1f..%.1f), cells %.1f (%.1f..%.1f)\n",
           dim, n, L, rc, (double)np / n, fabs(o.stats.total_measure / pow(L, dim) - 1), o.stats.n_empty,
           o.stats.max_vertices, o.stats.max_faces, o.stats.max_mismatch, o.stats.rc_needed, (double)wb / 1e6,
           (double)wb / n, sp.median * 1e9 / n, sp.min * 1e9 / n, sp.max * 1e9 / n, sc.median * 1e9 / n,
           sc.min * 1e9 / n, sc.max * 1e9 / n);
    *pairs = sp.median * 1e9 / n;
    *compute = sc.median * 1e9 / n;
    bu_report(*pairs, "ns/particle", BU_NO_ROOFLINE, "cells_pairs_%dd_%d", dim, n);
    bu_report(*compute, "ns/particle", BU_NO_ROOFLINE, "cells_compute_%dd_%d", dim, n);
    free(x); free(y); free(z); free(r);
}

/* max / min of v[0..n-1] */
static double spread(const double *v, int n) {
    double lo = v[0], hi = v[0];
    int k;
    for (k = 1; k < n; ++k) {
        if (v[k] < lo) lo = v[k];
        if (v[k] > hi) hi = v[k];
    }
    return hi / lo;
}

/* every size of one dimension, then the flatness of each cost over them */
static void run_dim(int dim, const int *sizes, int count) {
    double pairs[3], compute[3];
    int k;
    for (k = 0; k < count; ++k) run(dim, sizes[k], &pairs[k], &compute[k]);
    if (count < 2) return;
    printf("# %dD: cost flatness = max / min of the ns per particle over n = %d .. %d\n", dim, sizes[0],
           sizes[count - 1]);
    bu_report(spread(pairs, count), "ratio", BU_NO_ROOFLINE, "cells_pairs_%dd_flatness", dim);
    bu_report(spread(compute, count), "ratio", BU_NO_ROOFLINE, "cells_compute_%dd_flatness", dim);
}

int main(int argc, char **argv) {
    static const int sizes2[3] = {10000, 100000, 1000000}, sizes3[3] = {1000, 10000, 100000};
    int big = 0, a, want = 3; /* bit 0: 2D, bit 1: 3D */
    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--big") == 0) big = 1;
        else if (strcmp(argv[a], "--sorted") == 0) sorted_input = 1;
        else if (strcmp(argv[a], "--2d") == 0) want = 1;
        else if (strcmp(argv[a], "--3d") == 0) want = 2;
        else if (strcmp(argv[a], "--rc2") == 0 && a + 1 < argc) rc_opt[0] = atof(argv[++a]);
        else if (strcmp(argv[a], "--rc3") == 0 && a + 1 < argc) rc_opt[1] = atof(argv[++a]);
        else {
            fprintf(stderr, "usage: %s [--big] [--2d | --3d] [--sorted] [--rc2 RC] [--rc3 RC]\n", argv[0]);
            return 2;
        }
    }
    bu_set_cpu_clock(1);
    bu_begin("cells");
    if (want & 1) run_dim(2, sizes2, big ? 3 : 2);
    if (want & 2) run_dim(3, sizes3, big ? 3 : 2);
    bu_end();
    return 0;
}
