/* test_dem.c - tests of dem.h's sample builders (the hexagonal packing and the disc).

   The references are geometric and independent of the builder: a brute-force
   search over all pairs for disks at distance 2r (the definition of a link),
   the lattice's own coordination numbers, and the area of the periodic cell.
   Build: gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I. tests/test_dem.c -lm */
#include <float.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "dem.h"
#include "check.h"

/* ---- helpers ------------------------------------------------------------ */

typedef struct packing {
    int np, nl;
    dem_real *x, *y;
    int *row, *li, *lj;
} packing;

static int packing_build(const dem_hex *h, packing *pk) {
    int st = dem_hex_counts(h, &pk->np, &pk->nl);
    if (st) return st;
    pk->x = malloc(sizeof(dem_real) * (size_t)pk->np);
    pk->y = malloc(sizeof(dem_real) * (size_t)pk->np);
    pk->row = malloc(sizeof(int) * (size_t)pk->np);
    pk->li = malloc(sizeof(int) * (size_t)(pk->nl + 1));
    pk->lj = malloc(sizeof(int) * (size_t)(pk->nl + 1));
    return dem_hex_build(h, pk->x, pk->y, pk->row, pk->np, pk->li, pk->lj, pk->nl);
}

static void packing_free(packing *pk) {
    free(pk->x); free(pk->y); free(pk->row); free(pk->li); free(pk->lj);
}

/* Separation of disks a and b, with the minimum image in x when periodic. */
static double separation(const dem_hex *h, const packing *pk, int a, int b) {
    double dx = (double)pk->x[a] - (double)pk->x[b], dy = (double)pk->y[a] - (double)pk->y[b];
    if (h->periodic_x) {
        double w = 2.0 * (double)h->radius * h->cols;
        dx -= w * floor(dx / w + 0.5);
    }
    return sqrt(dx * dx + dy * dy);
}

/* Verifies one packing against the geometry: positions and row numbers as
   documented, every link of length 2r (mod the period), every touching pair
   linked exactly once (brute force over all pairs), the coordination numbers
   of the lattice, and the documented link order. */
static void verify_packing(const dem_hex *h, const char *label) {
    packing pk;
    double r = (double)h->radius, dy = sqrt(3.0) * r, tol = 1e-12 * (r > 1 ? r : 1);
    int st = packing_build(h, &pk), a, b, k;
    int bad_pos = 0, bad_len = 0, bad_range = 0, dup = 0, missing = 0, bad_order = 0, bad_coord = 0;
    int touching = 0;
    unsigned char *adj;
    int *coord;
    if (!CHECK(st == DEM_OK, "%s: build status %d (%s)", label, st, dem_status_message(st))) {
        packing_free(&pk);
        return;
    }
    adj = calloc((size_t)pk.np * (size_t)pk.np, 1);
    coord = calloc((size_t)pk.np, sizeof(int));
    /* positions: row k at y = r + k sqrt(3) r, disks left to right 2r apart,
       even rows start at x = r, odd rows at 2r (sealed) or 0 (periodic) */
    for (a = 0; a < pk.np; ++a) {
        int kr = pk.row[a], i0 = a, ok = kr >= 0 && kr < h->rows;
        double x0 = kr % 2 == 0 ? r : (h->periodic_x ? 0 : 2 * r);
        while (ok && i0 > 0 && pk.row[i0 - 1] == kr) --i0; /* first disk of the row */
        if (ok && (a == 0 ? kr != 0 : (kr != pk.row[a - 1] && kr != pk.row[a - 1] + 1))) ok = 0;
        if (ok && fabs((double)pk.y[a] - (r + kr * dy)) > tol) ok = 0;
        if (ok && fabs((double)pk.x[a] - (x0 + 2 * r * (a - i0))) > tol) ok = 0;
        if (ok && (pk.x[a] < 0 || pk.x[a] > 2 * r * h->cols)) ok = 0;
        bad_pos += !ok;
    }
    /* rows of cols disks, odd rows of cols - 1 when sealed */
    for (k = 0, a = 0; k < h->rows; ++k) {
        int n = 0, expect = h->periodic_x || k % 2 == 0 ? h->cols : h->cols - 1;
        while (a < pk.np && pk.row[a] == k) ++a, ++n;
        if (n != expect) ++bad_pos;
    }
    if (a != pk.np) ++bad_pos;
    for (k = 0; k < pk.nl; ++k) {
        a = pk.li[k]; b = pk.lj[k];
        if (a < 0 || a >= pk.np || b < 0 || b >= pk.np || a == b) { ++bad_range; continue; }
        if (fabs(separation(h, &pk, a, b) - 2 * r) > tol) ++bad_len;
        if (adj[(size_t)a * pk.np + b]) ++dup;
        adj[(size_t)a * pk.np + b] = adj[(size_t)b * pk.np + a] = 1;
        ++coord[a]; ++coord[b];
        /* documented order: increasing i, i < j except the in-row wrap link
           of a periodic row (its last disk to its first) */
        if (k > 0 && pk.li[k] < pk.li[k - 1]) ++bad_order;
        if (a > b && !(h->periodic_x && pk.row[a] == pk.row[b] && b == a - (h->cols - 1))) ++bad_order;
    }
    /* every pair at distance 2r is a link (other lattice distances are >= 2 sqrt(3) r) */
    for (a = 0; a < pk.np; ++a)
        for (b = a + 1; b < pk.np; ++b)
            if (fabs(separation(h, &pk, a, b) - 2 * r) < 1e-9 * r) {
                ++touching;
                if (!adj[(size_t)a * pk.np + b]) ++missing;
            }
    for (a = 0; a < pk.np; ++a) {
        int kr = pk.row[a], expect = -1;
        int first = a == 0 || pk.row[a - 1] != kr, last = a == pk.np - 1 || pk.row[a + 1] != kr;
        if (h->periodic_x) expect = h->rows == 1 ? 2 : (kr == 0 || kr == h->rows - 1 ? 4 : 6);
        else if (kr > 0 && kr < h->rows - 1 && !first && !last) expect = 6;
        if (expect >= 0 && coord[a] != expect) ++bad_coord;
    }
    CHECK(bad_pos == 0, "%s: %d disks off their documented position or row", label, bad_pos);
    CHECK(bad_range == 0, "%s: %d links out of range or self links", label, bad_range);
    CHECK(bad_len == 0, "%s: %d links not of length 2r", label, bad_len);
    CHECK(dup == 0, "%s: %d duplicate links", label, dup);
    CHECK(missing == 0, "%s: %d touching pairs without a link", label, missing);
    CHECK(touching == pk.nl, "%s: %d touching pairs, %d links", label, touching, pk.nl);
    CHECK(bad_coord == 0, "%s: %d disks with a wrong coordination number", label, bad_coord);
    CHECK(bad_order == 0, "%s: %d links out of the documented order", label, bad_order);
    free(adj);
    free(coord);
    packing_free(&pk);
}

/* ---- test groups -------------------------------------------------------- */

/* The paper's sample: 68 rows alternating 30 and 29 disks, 2006 disks, 5824 links. */
static void test_paper_packing(void) {
    dem_hex h = {68, 30, 1.0, 0};
    int np = -1, nl = -1, st = dem_hex_counts(&h, &np, &nl);
    CHECK(st == DEM_OK, "counts status %d", st);
    CHECK(np == 2006, "paper packing: %d particles, expected 2006", np);
    CHECK(nl == 5824, "paper packing: %d links, expected 5824", nl);
    verify_packing(&h, "sealed 68x30 r=1");
    h.radius = 0.37; /* a radius that is not a power of two */
    verify_packing(&h, "sealed 68x30 r=0.37");
}

/* Periodic sides: 4 neighbours in the top and bottom rows, 6 elsewhere, and
   the links across the period are 2r long modulo the period. */
static void test_periodic_packing(void) {
    dem_hex h = {68, 30, 1.0, 1};
    int np = -1, nl = -1;
    CHECK(dem_hex_counts(&h, &np, &nl) == DEM_OK, "periodic counts");
    CHECK(np == 68 * 30, "periodic: %d particles", np);
    CHECK(nl == 68 * 30 + 67 * 2 * 30, "periodic: %d links", nl);
    verify_packing(&h, "periodic 68x30 r=1");
    h.radius = 2.5;
    h.rows = 7; h.cols = 3; /* the smallest period */
    verify_packing(&h, "periodic 7x3 r=2.5");
}

/* dem_hex_counts must size exactly what dem_hex_build writes, and the build
   must be geometrically right, for every small size and both side types. */
static void test_counts_match_build(void) {
    int rows, cols, per, bad = 0, tried = 0;
    for (per = 0; per <= 1; ++per)
        for (rows = 1; rows <= 14; ++rows)
            for (cols = 1; cols <= 14; ++cols) {
                dem_hex h;
                packing pk;
                int np, nl, st;
                h.rows = rows; h.cols = cols; h.radius = 0.75; h.periodic_x = per;
                if (per ? cols < 3 : (rows > 1 && cols < 2)) continue; /* invalid specs */
                st = dem_hex_counts(&h, &np, &nl);
                if (st != DEM_OK) { ++bad; continue; }
                /* build into buffers exactly as big as counted; ASan sees any overrun */
                st = packing_build(&h, &pk);
                if (st != DEM_OK || pk.np != np || pk.nl != nl) ++bad;
                packing_free(&pk);
                ++tried;
                if (rows <= 9 && cols <= 9) { /* full geometric check on the smaller ones */
                    char label[64];
                    sprintf(label, "%s %dx%d", per ? "periodic" : "sealed", rows, cols);
                    verify_packing(&h, label);
                }
            }
    CHECK(bad == 0, "%d of %d sizes where counts and build disagree", bad, tried);
    CHECK(tried == 14 * 14 + 14 * 12 - 13, "tried %d sizes", tried);
}

/* Too small a buffer: DEM_ERR_CAPACITY and not a byte written. */
static void test_capacity(void) {
    enum { CAP = 200 };
    dem_hex h = {5, 4, 1.0, 0};
    dem_real x[CAP], y[CAP];
    int row[CAP], li[CAP], lj[CAP], np = 0, nl = 0, i, untouched = 1;
    int st = dem_hex_counts(&h, &np, &nl);
    CHECK(st == DEM_OK && np < CAP && nl < CAP, "sizes %d %d", np, nl);
    for (i = 0; i < CAP; ++i) { x[i] = y[i] = -777.0; row[i] = li[i] = lj[i] = -12345; }
    st = dem_hex_build(&h, x, y, row, np - 1, li, lj, nl);
    CHECK(st == DEM_ERR_CAPACITY, "particle capacity np-1: status %d", st);
    st = dem_hex_build(&h, x, y, row, np, li, lj, nl - 1);
    CHECK(st == DEM_ERR_CAPACITY, "link capacity nl-1: status %d", st);
    st = dem_hex_build(&h, x, y, row, 0, li, lj, 0);
    CHECK(st == DEM_ERR_CAPACITY, "zero capacity: status %d", st);
    for (i = 0; i < CAP; ++i)
        if (x[i] != -777.0 || y[i] != -777.0 || row[i] != -12345 || li[i] != -12345 || lj[i] != -12345)
            untouched = 0;
    CHECK(untouched, "a failed build wrote into the caller's buffers");
    /* exact capacity works and writes exactly np disks and nl links */
    st = dem_hex_build(&h, x, y, row, np, li, lj, nl);
    CHECK(st == DEM_OK, "exact capacity: status %d", st);
    CHECK(x[np] == -777.0 && row[np] == -12345 && li[nl] == -12345 && x[np - 1] != -777.0 &&
              li[nl - 1] != -12345, "build wrote beyond (or short of) its counts");
    /* row is optional */
    CHECK(dem_hex_build(&h, x, y, NULL, np, li, lj, nl) == DEM_OK, "row == NULL");
}

/* Invalid specifications give DEM_ERR_INVALID_ARGUMENT from both functions,
   and the build writes nothing. */
static void test_invalid(void) {
    struct { dem_hex h; const char *why; } bad[] = {
        {{0, 30, 1.0, 0}, "rows 0"},
        {{-3, 30, 1.0, 0}, "rows < 0"},
        {{68, 0, 1.0, 0}, "cols 0"},
        {{68, 1, 1.0, 0}, "sealed, 2+ rows of 1 column (odd rows would be empty)"},
        {{68, 30, 0.0, 0}, "radius 0"},
        {{68, 30, -1.0, 0}, "radius < 0"},
        {{68, 30, NAN, 0}, "radius NaN"},
        {{68, 30, HUGE_VAL, 0}, "radius inf"},
        {{68, 2, 1.0, 1}, "periodic, cols 2"},
        {{68, 1, 1.0, 1}, "periodic, cols 1"},
        {{1, 2, 1.0, 1}, "periodic, 1 row of 2"},
    };
    dem_real x[4], y[4];
    int li[4], lj[4], i, np = -5, nl = -5;
    for (i = 0; i < (int)(sizeof bad / sizeof bad[0]); ++i) {
        int st = dem_hex_counts(&bad[i].h, &np, &nl), j, untouched = 1;
        CHECK(st == DEM_ERR_INVALID_ARGUMENT, "counts, %s: status %d", bad[i].why, st);
        for (j = 0; j < 4; ++j) { x[j] = y[j] = -1.5; li[j] = lj[j] = -9; }
        st = dem_hex_build(&bad[i].h, x, y, NULL, 4, li, lj, 4);
        CHECK(st == DEM_ERR_INVALID_ARGUMENT, "build, %s: status %d", bad[i].why, st);
        for (j = 0; j < 4; ++j) untouched &= x[j] == -1.5 && y[j] == -1.5 && li[j] == -9 && lj[j] == -9;
        CHECK(untouched, "build, %s: wrote into the buffers", bad[i].why);
    }
    CHECK(np == -5 && nl == -5, "failed counts wrote the sizes (%d, %d)", np, nl);
    CHECK(dem_hex_counts(NULL, &np, &nl) == DEM_ERR_INVALID_ARGUMENT, "NULL spec");
    {
        dem_hex one = {1, 1, 1.0, 0}, h = {2, 2, 1.0, 0};
        int st = dem_hex_counts(&one, &np, &nl);
        CHECK(st == DEM_OK && np == 1 && nl == 0, "1x1 sealed: %d, %d disks, %d links", st, np, nl);
        CHECK(dem_hex_build(&one, x, y, NULL, 1, NULL, NULL, 0) == DEM_OK, "1x1 with no link buffers");
        CHECK(dem_hex_build(&h, NULL, y, NULL, 4, li, lj, 4) == DEM_ERR_INVALID_ARGUMENT, "x NULL");
        CHECK(dem_hex_build(&h, x, NULL, NULL, 4, li, lj, 4) == DEM_ERR_INVALID_ARGUMENT, "y NULL");
        CHECK(dem_hex_build(&h, x, y, NULL, 4, NULL, lj, 4) == DEM_ERR_INVALID_ARGUMENT, "li NULL");
    }
    /* more disks or links than an int counts */
    {
        dem_hex big = {70000, 70000, 1.0, 0}, links_only = {40000, 25000, 1.0, 0};
        CHECK(dem_hex_counts(&big, &np, &nl) == DEM_ERR_TOO_LARGE, "4.9e9 disks");
        CHECK(dem_hex_counts(&links_only, &np, &nl) == DEM_ERR_TOO_LARGE, "1e9 disks, 3e9 links");
    }
}

/* Cell area, row spacing and width against the geometry: the periodic cell
   (width 2 r cols, height rows sqrt(3) r) holds rows cols disks, so each
   disk's Voronoi cell has area 2 r cols rows sqrt(3) r / (rows cols). */
static void test_geometry_helpers(void) {
    double radii[] = {1.0, 0.5, 0.37, 3.0};
    int i;
    for (i = 0; i < 4; ++i) {
        double r = radii[i];
        dem_hex h = {68, 30, 0, 1};
        h.radius = r;
        CHECK_REL(dem_hex_cell_area(r), (2 * r * 30) * (68 * sqrt(3.0) * r) / (68 * 30), 1e-15,
                  "cell area = periodic cell area / disks");
        CHECK_REL(dem_hex_cell_area(r), sqrt(3.0) / 2 * (2 * r) * (2 * r), 1e-15,
                  "cell area = (sqrt(3)/2)(2r)^2");
        CHECK_REL(dem_hex_row_spacing(r), sqrt((2 * r) * (2 * r) - r * r), 1e-15,
                  "row spacing = height of the touching triangle");
        CHECK_REL(dem_hex_width(&h), 60 * r, 1e-15, "width 2 r cols");
    }
}

/* ---- regressions: sizes near INT_MAX, radii near the largest double ------- */

/* The documented counts in 64-bit integers (an independent evaluation). */
static void hex_counts_u64(long long rows, long long cols, int periodic, long long *np, long long *nl) {
    if (periodic) {
        *np = rows * cols;
        *nl = rows * cols + (rows - 1) * 2 * cols;
    } else {
        long long even = (rows + 1) / 2, odd = rows / 2;
        *np = even * cols + odd * (cols - 1);
        *nl = even * (cols - 1) + odd * (cols - 2 > 0 ? cols - 2 : 0) + (rows - 1) * 2 * (cols - 1);
    }
}

/* Rows or cols near INT_MAX: the counts agree with the 64-bit closed form, or
   the status is DEM_ERR_TOO_LARGE exactly when one exceeds INT_MAX, and no
   int overflows on the way (built with -fsanitize=undefined, the old
   (rows + 1) / 2 was a signed overflow). */
static void test_hex_counts_large(void) {
    static const int sizes[][3] = {
        {INT_MAX, 2, 0}, {INT_MAX, 3, 1}, {INT_MAX - 1, 2, 0}, {2, INT_MAX, 0}, {1, INT_MAX, 0},
        {1, INT_MAX, 1}, {1, INT_MAX - 1, 0}, {46341, 46341, 0}, {46340, 46340, 1}, {3, 715827882, 0},
        {2, 1073741824, 0}, {1, 1073741825, 1}, {65535, 32769, 0}};
    int k, bad = 0;
    for (k = 0; k < (int)(sizeof sizes / sizeof sizes[0]); ++k) {
        dem_hex h = dem_default_hex();
        long long np64, nl64;
        int np = -7, nl = -7, st, too_large;
        h.rows = sizes[k][0]; h.cols = sizes[k][1]; h.periodic_x = sizes[k][2];
        hex_counts_u64(h.rows, h.cols, h.periodic_x, &np64, &nl64);
        too_large = np64 > INT_MAX || nl64 > INT_MAX;
        st = dem_hex_counts(&h, &np, &nl);
        if (too_large ? st != DEM_ERR_TOO_LARGE || np != -7 || nl != -7
                      : st != DEM_OK || np != np64 || nl != nl64) {
            ++bad;
            printf("  rows %d cols %d periodic %d: status %d, %d disks, %d links; expected %s %lld, %lld\n", h.rows,
                   h.cols, h.periodic_x, st, np, nl, too_large ? "TOO_LARGE" : "OK", np64, nl64);
        }
    }
    CHECK(bad == 0, "%d of the sizes near INT_MAX counted wrongly", bad);
}

/* A radius whose sample does not fit in dem_real: refused by both, nothing
   written (it gave DEM_OK with x = inf); the largest radius that fits builds
   finite positions. */
static void test_hex_huge_radius(void) {
    dem_real x[16], y[16];
    int li[32], lj[32], i, np, nl, st, finite = 1, untouched = 1;
    dem_hex h = dem_default_hex();
    h.rows = 2; h.cols = 2; h.radius = 1e308;
    for (i = 0; i < 16; ++i) x[i] = y[i] = -3;
    st = dem_hex_build(&h, x, y, NULL, 16, li, lj, 32);
    for (i = 0; i < 16; ++i) untouched &= x[i] == -3 && y[i] == -3;
    CHECK(st == DEM_ERR_INVALID_ARGUMENT && untouched, "radius 1e308: build status %d (%s), buffers %s", st,
          dem_status_message(st), untouched ? "untouched" : "written");
    CHECK(dem_hex_counts(&h, &np, &nl) == DEM_ERR_INVALID_ARGUMENT, "radius 1e308: counts refused");
    h.radius = (dem_real)(DBL_MAX / 16); /* 4 r cols = DBL_MAX / 2: fits */
    st = dem_hex_build(&h, x, y, NULL, 16, li, lj, 32);
    dem_hex_counts(&h, &np, &nl);
    for (i = 0; i < np; ++i) finite &= x[i] - x[i] == 0 && y[i] - y[i] == 0;
    CHECK(st == DEM_OK && finite, "radius DBL_MAX / 16: status %d, positions finite %d", st, finite);
    CHECK(dem_hex_width(&h) - dem_hex_width(&h) == 0, "its width is finite");
}

/* ---- the disc ----------------------------------------------------------------- */

/* The independent reference: the triangular lattice about a disk, points
   r (2 i + k, sqrt(3) k) for all integers i, k, kept when their squared
   distance in units of r^2, (2 i + k)^2 + 3 k^2 (an integer), is within
   (R / r)^2 (1 + 1e-12). */
typedef struct lattice_pt { double x, y; } lattice_pt;

static int cmp_pt(const void *a, const void *b) {
    const lattice_pt *p = (const lattice_pt *)a, *q = (const lattice_pt *)b;
    if (p->y != q->y) return p->y < q->y ? -1 : 1;
    return (p->x > q->x) - (p->x < q->x);
}

static int lattice_disc(double R, double r, lattice_pt *out, int cap) {
    long long i, k, m = (long long)(R / r) + 2, n = 0;
    double lim = (R / r) * (R / r) * (1 + 1e-12);
    for (k = -m; k <= m; ++k)
        for (i = -2 * m; i <= 2 * m; ++i) {
            long long u = 2 * i + k, d2 = u * u + 3 * k * k;
            if ((double)d2 > lim) continue;
            if (n < cap) { out[n].x = r * (double)u; out[n].y = r * sqrt(3.0) * (double)k; }
            ++n;
        }
    return (int)n;
}

static void verify_disc(double R, double r) {
    enum { CAP = 4000 };
    static lattice_pt ref[CAP], got[CAP];
    static dem_real x[CAP], y[CAP];
    static int li[3 * CAP], lj[3 * CAP], deg[CAP];
    static unsigned char lost[CAP];
    dem_disc d = dem_default_disc();
    int np = -1, nl = -1, nref, st, i, j, k, bad_pos = 0, bad_link = 0, bad_lost = 0, links = 0, dup = 0;
    double tol = 1e-9 * r;
    d.radius = R; d.disk_radius = (dem_real)r;
    st = dem_disc_counts(&d, &np, &nl);
    nref = lattice_disc(R, r, ref, CAP);
    if (!CHECK(st == DEM_OK && np == nref && np <= CAP && nl <= 3 * CAP,
               "R %g r %g: status %d, %d disks (lattice: %d)", R, r, st, np, nref)) return;
    st = dem_disc_build(&d, x, y, lost, np, li, lj, nl);
    CHECK(st == DEM_OK, "R %g: build status %d", R, st);
    /* the same points as the lattice's (sorted, to tolerance), one of them the centre */
    for (i = 0; i < np; ++i) { got[i].x = (double)x[i]; got[i].y = (double)y[i]; }
    qsort(got, (size_t)np, sizeof got[0], cmp_pt);
    qsort(ref, (size_t)np, sizeof ref[0], cmp_pt);
    for (i = 0; i < np; ++i)
        if (fabs(got[i].x - ref[i].x) > tol || fabs(got[i].y - ref[i].y) > tol) ++bad_pos;
    /* links: exactly the pairs at distance 2r (brute force), each once */
    memset(deg, 0, sizeof deg);
    for (k = 0; k < nl; ++k) {
        double dx = (double)x[lj[k]] - (double)x[li[k]], dy = (double)y[lj[k]] - (double)y[li[k]];
        if (li[k] < 0 || li[k] >= np || lj[k] < 0 || lj[k] >= np || fabs(sqrt(dx * dx + dy * dy) - 2 * r) > tol)
            ++bad_link;
        else { ++deg[li[k]]; ++deg[lj[k]]; }
        for (j = 0; j < k && nl < 400; ++j)
            dup += (li[j] == li[k] && lj[j] == lj[k]) || (li[j] == lj[k] && lj[j] == li[k]);
    }
    for (i = 0; i < np; ++i)
        for (j = i + 1; j < np; ++j) {
            double dx = (double)x[j] - (double)x[i], dy = (double)y[j] - (double)y[i];
            links += fabs(sqrt(dx * dx + dy * dy) - 2 * r) < tol;
        }
    for (i = 0; i < np; ++i) bad_lost += lost[i] != 6 - deg[i];
    CHECK(bad_pos == 0, "R %g r %g: %d disks off the lattice disc", R, r, bad_pos);
    CHECK(bad_link == 0 && dup == 0 && links == nl, "R %g r %g: %d bad links, %d repeated, %d touching pairs, %d links",
          R, r, bad_link, dup, links, nl);
    CHECK(bad_lost == 0, "R %g r %g: %d disks whose lost count is not 6 - their links", R, r, bad_lost);
}

static void test_disc(void) {
    static const double radii[] = {0.5, 1, 2, 2.5, 3.0001, 5, 10.3, 20, 30};
    enum { CAP = 64 };
    dem_disc d = dem_default_disc();
    dem_real x[CAP], y[CAP];
    int li[CAP], lj[CAP], np = 0, nl = 0, i, untouched = 1, st;
    for (i = 0; i < (int)(sizeof radii / sizeof radii[0]); ++i) verify_disc(radii[i], 1);
    verify_disc(3.7, 0.37);
    verify_disc(11, 0.37);
    /* R = 2 r: the centre and its 6 neighbours, 6 spokes and a ring of 6 links */
    d.radius = 2; d.disk_radius = 1;
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_OK && np == 7 && nl == 12, "R = 2: %d disks, %d links", np, nl);
    /* capacity and invalid specs: a status, nothing written */
    for (i = 0; i < CAP; ++i) x[i] = y[i] = -5;
    st = dem_disc_build(&d, x, y, NULL, np - 1, li, lj, CAP);
    CHECK(st == DEM_ERR_CAPACITY, "disc capacity np - 1: %d", st);
    st = dem_disc_build(&d, x, y, NULL, np, li, lj, nl - 1);
    CHECK(st == DEM_ERR_CAPACITY, "disc link capacity nl - 1: %d", st);
    d.radius = NAN;
    CHECK(dem_disc_build(&d, x, y, NULL, CAP, li, lj, CAP) == DEM_ERR_INVALID_ARGUMENT, "R NaN");
    d.radius = -1;
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_ERR_INVALID_ARGUMENT, "R < 0");
    d.radius = 2; d.disk_radius = 0;
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_ERR_INVALID_ARGUMENT, "r = 0");
    d.radius = 1e300; d.disk_radius = 1;
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_ERR_TOO_LARGE, "R = 1e300 r");
    d.radius = 4e4; /* a block of 1.8e9 disks and 5.5e9 links: more than an int counts */
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_ERR_TOO_LARGE, "R = 4e4 r");
    CHECK(dem_disc_counts(NULL, &np, &nl) == DEM_ERR_INVALID_ARGUMENT, "NULL spec");
    /* R = 2e4 r, counted at once: 3.6e8 disks, pi R^2 over a disk's cell 2 sqrt(3) r^2
       to the rim's share (a relative 2e-4 of rim disks), and 3 links a disk less
       the rim's missing ones (fewer than 3 per rim disk, pi R / r of them) */
    d.radius = 2e4; d.disk_radius = 1;
    st = dem_disc_counts(&d, &np, &nl);
    CHECK(st == DEM_OK && fabs(np / (3.14159265358979323846 * 4e8 / (2 * sqrt(3.0))) - 1) < 2e-4 && 3.0 * np - nl > 0 &&
              3.0 * np - nl < 3 * 3.14159265358979323846 * 2e4,
          "R = 2e4 r: %d, %d disks, %d links", st, np, nl);
    for (i = 0; i < CAP; ++i) untouched &= x[i] == -5 && y[i] == -5;
    CHECK(untouched, "a refused disc build wrote into the buffers");
    /* R^2 would overflow: the cut is made in units of r (10 radii, as at r = 1) */
    {
        static dem_real xs[400], ys[400], x1[400], y1[400];
        static int ls[1200], ms[1200];
        int n1 = 0, l1 = 0, same = 1;
        d.radius = 10; d.disk_radius = 1;
        dem_disc_counts(&d, &n1, &l1);
        dem_disc_build(&d, x1, y1, NULL, 400, ls, ms, 1200);
        d.radius = 1e200; d.disk_radius = 1e199;
        st = dem_disc_counts(&d, &np, &nl);
        CHECK(st == DEM_OK && np == n1 && nl == l1 && np == lattice_disc(10, 1, NULL, 0),
              "R = 1e200, r = 1e199: %d disks (%d at R = 10, r = 1)", np, n1);
        st = dem_disc_build(&d, xs, ys, NULL, 400, ls, ms, 1200);
        for (i = 0; st == DEM_OK && i < np; ++i)
            same &= fabs((double)xs[i] / 1e199 - (double)x1[i]) < 1e-12 && fabs((double)ys[i] / 1e199 - (double)y1[i]) < 1e-12;
        CHECK(st == DEM_OK && same, "R = 1e200, r = 1e199: the R = 10 disc scaled by 1e199");
    }
    /* the default: the paper's R = 48 sample */
    d = dem_default_disc();
    CHECK(dem_disc_counts(&d, &np, &nl) == DEM_OK && np == lattice_disc(48, 1, NULL, 0), "default disc: %d disks", np);
}

/* Every status has its own message; unknown ones still get a message. */
static void test_status_messages(void) {
    int codes[] = {DEM_OK, DEM_ERR_INVALID_ARGUMENT, DEM_ERR_CAPACITY, DEM_ERR_TOO_LARGE, DEM_ERR_NON_FINITE,
                   DEM_ERR_BLOW_UP, DEM_ERR_BAD_PARTICLE, DEM_ERR_BAD_STATE, DEM_ERR_BAD_BOND, DEM_ERR_BAD_WALL,
                   DEM_ERR_BAD_PARAMS, DEM_ERR_BAD_STEP, DEM_ERR_WORK_SIZE, DEM_ERR_NOT_PREPARED,
                   DEM_ERR_UNSTABLE, DEM_ERR_NO_STABLE_STEP};
    int unknown[] = {1, -99, 99, -1000};
    int i, j, n = (int)(sizeof codes / sizeof codes[0]);
    for (i = 0; i < n; ++i) {
        const char *m = dem_status_message(codes[i]);
        CHECK(m && m[0], "status %d has no message", codes[i]);
        for (j = 0; j < i; ++j)
            CHECK(strcmp(m, dem_status_message(codes[j])) != 0, "statuses %d and %d share \"%s\"",
                  codes[i], codes[j], m);
    }
    for (i = 0; i < 4; ++i) {
        const char *m = dem_status_message(unknown[i]);
        int distinct = m != NULL && m[0];
        for (j = 0; distinct && j < n; ++j) distinct = strcmp(m, dem_status_message(codes[j])) != 0;
        CHECK(distinct, "unknown status %d: message \"%s\"", unknown[i], m ? m : "(null)");
    }
}

int main(void) {
    RUN(test_paper_packing);
    RUN(test_periodic_packing);
    RUN(test_counts_match_build);
    RUN(test_capacity);
    RUN(test_invalid);
    RUN(test_geometry_helpers);
    RUN(test_hex_counts_large);
    RUN(test_hex_huge_radius);
    RUN(test_disc);
    RUN(test_status_messages);
    return check_summary();
}
