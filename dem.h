/* dem.h - 2D discrete elements for coaldiff, header-only C99.

   WHAT IS HERE NOW
   Packing builders, the geometry every scene starts from:
     the regular hexagonal packing of equal disks of radius r: rows of disks
     touching along x, rows sqrt(3) r apart, odd rows shifted by r, and a link
     between every pair of touching disks (distance exactly 2r).

   WHAT IS NOT HERE YET
   The mechanics (disks with velocity and rotation, breakable bonds, frictional
   contacts, rigid walls, neighbour grid, integrator) is planned for this header
   and not written: nothing below moves a particle.

   THE HEXAGONAL PACKING
   Rows k = 0 .. rows-1 from the bottom, centres at y = r + k sqrt(3) r.
     sealed sides (periodic_x = 0): even rows hold cols disks at x = r + 2 r i,
       odd rows cols-1 disks at x = 2r + 2 r i, so both sides are flush with
       x = 0 and x = 2 r cols. The paper's sample is rows = 68, cols = 30:
       2006 disks and 5824 links.
       links = sum over rows of (n_row - 1) + (rows - 1) 2 (cols - 1).
     periodic sides (periodic_x = 1): every row holds cols disks, even rows at
       x = r + 2 r i, odd rows at x = 2 r i, period 2 r cols; the last disk of a
       row is linked to the first. Needs cols >= 3 (else links repeat).
       links = rows cols + (rows - 1) 2 cols.
   Disks are numbered row by row, left to right; every link has i < j except
   the periodic wrap links, and links are listed in increasing i.
   The Voronoi cell of a disk in the packing has area (sqrt(3)/2)(2r)^2
   (dem_hex_cell_area), the measure coaldiff.h divides amounts by.

   API
     dem_hex_counts(&spec, &n_particles, &n_links)     sizes, to allocate
     dem_hex_build(&spec, x, y, row, cap_p, li, lj, cap_l)
     dem_hex_cell_area(r), dem_hex_row_spacing(r), dem_hex_width(&spec)
     dem_status_message(status)

   CONFIGURATION (define before including)
     DEM_REAL   floating type of positions (default double)
     DEM_FN     function attributes (default static inline)

   LICENCE: MIT (see coaldiff.h for the full text).
*/
#ifndef DEM_H
#define DEM_H

#include <math.h>
#include <stddef.h>

#ifndef DEM_REAL
#define DEM_REAL double
#endif
#ifndef DEM_FN
#define DEM_FN static inline
#endif

typedef DEM_REAL dem_real;

#define DEM__STATUS_LIST(X)                                                          \
    X(DEM_OK, 0, "ok")                                                                \
    X(DEM_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, too few rows or columns, radius not positive and finite)") \
    X(DEM_ERR_CAPACITY, -2, "a caller buffer is smaller than the count the builder needs; nothing was written") \
    X(DEM_ERR_TOO_LARGE, -3, "the packing has more particles or links than an int can count")

enum {
#define DEM__ENUM(name, value, text) name = value,
    DEM__STATUS_LIST(DEM__ENUM)
#undef DEM__ENUM
    DEM__STATUS_END
};

DEM_FN const char *dem_status_message(int status) {
    switch (status) {
#define DEM__CASE(name, value, text) case value: return #name ": " text;
        DEM__STATUS_LIST(DEM__CASE)
#undef DEM__CASE
    default: return "unknown dem status";
    }
}

/* ---- the regular hexagonal packing ----------------------------------------- */

typedef struct dem_hex {
    int rows;          /* number of rows, >= 1 */
    int cols;          /* disks in the even rows (and in every row when periodic) */
    dem_real radius;   /* disk radius r > 0 */
    int periodic_x;    /* 0: sealed, flush sides; 1: periodic in x */
} dem_hex;

DEM_FN dem_real dem_hex_cell_area(dem_real r) { return (dem_real)(2 * sqrt(3.0)) * r * r; }
DEM_FN dem_real dem_hex_row_spacing(dem_real r) { return (dem_real)sqrt(3.0) * r; }
/* Width of the sample: 2 r cols (the period when periodic_x). */
DEM_FN dem_real dem_hex_width(const dem_hex *h) { return 2 * h->radius * (dem_real)h->cols; }

DEM_FN int dem__hex_valid(const dem_hex *h) {
    double r;
    if (!h || h->rows < 1 || h->cols < 1) return 0;
    r = (double)h->radius;
    if (!(r > 0) || r - r != 0) return 0;
    if (h->periodic_x) return h->cols >= 3;
    return h->rows == 1 || h->cols >= 2;
}

DEM_FN int dem__hex_row_count(const dem_hex *h, int k) {
    return h->periodic_x || k % 2 == 0 ? h->cols : h->cols - 1;
}

DEM_FN int dem_hex_counts(const dem_hex *h, int *n_particles, int *n_links) {
    double np, nl;
    if (!dem__hex_valid(h)) return DEM_ERR_INVALID_ARGUMENT;
    if (h->periodic_x) {
        np = (double)h->rows * h->cols;
        nl = np + 2.0 * (h->rows - 1) * h->cols;
    } else {
        int even = (h->rows + 1) / 2, odd = h->rows / 2;
        np = (double)even * h->cols + (double)odd * (h->cols - 1);
        nl = (double)even * (h->cols - 1) + (double)odd * (h->cols - 2 > 0 ? h->cols - 2 : 0) +
             2.0 * (h->rows - 1) * (h->cols - 1);
    }
    if (np > 2147483647.0 || nl > 2147483647.0) return DEM_ERR_TOO_LARGE;
    if (n_particles) *n_particles = (int)np;
    if (n_links) *n_links = (int)nl;
    return DEM_OK;
}

/* Index of disk i of row k, with i taken modulo the row when periodic;
   -1 when the disk does not exist. */
DEM_FN int dem__hex_index(const dem_hex *h, int k, int i) {
    int n = dem__hex_row_count(h, k);
    int start = h->periodic_x ? k * h->cols : (k / 2) * (2 * h->cols - 1) + (k % 2) * h->cols;
    if (h->periodic_x) i = ((i % n) + n) % n;
    if (i < 0 || i >= n) return -1;
    return start + i;
}

/* Writes positions (and row numbers, if row != NULL) and links. Fails with
   DEM_ERR_CAPACITY, writing nothing, when a buffer is too small. */
DEM_FN int dem_hex_build(const dem_hex *h, dem_real *x, dem_real *y, int *row, int cap_particles,
                         int *li, int *lj, int cap_links) {
    int np, nl, k, i, m = 0, p = 0;
    int st = dem_hex_counts(h, &np, &nl);
    dem_real r, dy;
    if (st) return st;
    if (!x || !y || (nl > 0 && (!li || !lj))) return DEM_ERR_INVALID_ARGUMENT;
    if (cap_particles < np || cap_links < nl) return DEM_ERR_CAPACITY;
    r = h->radius;
    dy = dem_hex_row_spacing(r);
    for (k = 0; k < h->rows; ++k) {
        int n = dem__hex_row_count(h, k);
        /* odd rows sit r to the right (sealed) or r to the left (periodic) of even rows */
        dem_real x0 = k % 2 == 0 ? r : (h->periodic_x ? 0 : 2 * r);
        /* in an odd row, disk i touches disks i+off and i+off+1 of the next row */
        int up = k % 2 == 0 ? (h->periodic_x ? 0 : -1) : (h->periodic_x ? -1 : 0);
        for (i = 0; i < n; ++i, ++p) {
            int right = dem__hex_index(h, k, i + 1), a, b;
            x[p] = x0 + 2 * r * (dem_real)i;
            y[p] = r + dy * (dem_real)k;
            if (row) row[p] = k;
            if (right >= 0) { li[m] = p; lj[m] = right; ++m; }
            if (k + 1 == h->rows) continue;
            /* upper neighbours at x -/+ r */
            a = dem__hex_index(h, k + 1, i + up);
            b = dem__hex_index(h, k + 1, i + up + 1);
            if (a >= 0) { li[m] = p; lj[m] = a; ++m; }
            if (b >= 0) { li[m] = p; lj[m] = b; ++m; }
        }
    }
    return m == nl ? DEM_OK : DEM_ERR_INVALID_ARGUMENT;
}

#endif /* DEM_H */
