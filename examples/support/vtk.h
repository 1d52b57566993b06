/* vtk.h - legacy VTK (ASCII, "DataFile Version 3.0") writers, readable by
 *         ParaView and VisIt.
 *
 * Part of the coaldiff example support code. Self-contained: needs only
 * libc and libm; no POSIX features. C99 and C++11.
 *
 *   int sup_vtk_particles(path, title, n, x, y, radius,
 *                         nscalars, names, scalars, nlinks, link_i, link_j)
 *       POLYDATA: points (x, y, 0), one vertex per particle, one line per
 *       link, POINT_DATA "radius" plus each named scalar.
 *   int sup_vtk_grid(path, title, nx, ny, x0, y0, dx, nscalars, names, scalars)
 *       STRUCTURED_POINTS, one CELL per lattice site, CELL_DATA scalars.
 *   int sup_vtk_particles_fp(f, ...), sup_vtk_grid_fp(f, ...)
 *       the same, written to an open stream (not closed).
 *
 * All return 0, or -1 with errno set (EINVAL for bad arguments, in which
 * case nothing is written; otherwise the error of the failing call). The
 * path variants remove a partly written file.
 *
 * Arrays: scalars[k] is a const double array for names[k]; declare them
 * as `const char *names[]` and `const double *scalars[]` to pass them
 * without casts in C. Names are made VTK-safe (whitespace and control
 * characters become '_'). Values are written with 12 significant digits.
 * Non-finite values are NOT written as "nan"/"inf" (the legacy reader
 * of VTK 9.1, as in ParaView 5.10, then drops the file's arrays, and
 * other versions differ): NaN becomes SUP_VTK_NAN
 * (default -1e30) and +-inf becomes +-SUP_VTK_INF (default 1e300);
 * threshold them away in ParaView. ParaView: in the particle
 * file use a "Glyph" filter (sphere, scale by "radius", scale factor 2 =
 * diameter) or "Point Gaussian" to see discs.
 *
 * Names ending in '_' are internal.
 */
#ifndef SUP_VTK_H
#define SUP_VTK_H

#include <errno.h>
#include <math.h>
#include <stdio.h>

/* ------------------------------------------------------------- helpers */

/* Stand-ins for non-finite values, which the legacy ASCII reader of
 * VTK 9.1 cannot parse (one "nan" and it drops the remaining arrays).
 * Define before including to change. */
#ifndef SUP_VTK_NAN
#define SUP_VTK_NAN (-1e30)
#endif
#ifndef SUP_VTK_INF
#define SUP_VTK_INF (1e300)
#endif

static inline void sup_vtk_num_(FILE *f, double v, char sep)
{
    if (isnan(v)) v = SUP_VTK_NAN;
    else if (isinf(v)) v = v > 0 ? SUP_VTK_INF : -(SUP_VTK_INF);
    fprintf(f, "%.12g%c", v, sep);
}

/* One header line: no line breaks, at most 255 characters. */
static inline void sup_vtk_header_(FILE *f, const char *title)
{
    int n = 0;
    fputs("# vtk DataFile Version 3.0\n", f);
    for (; title && *title && n < 255; title++, n++) {
        unsigned char c = (unsigned char)*title;
        fputc(c < 0x20 ? ' ' : c, f);
    }
    if (n == 0) fputs("coaldiff", f);
    fputs("\nASCII\n", f);
}

/* Array name without whitespace (legacy format separates by blanks). */
static inline void sup_vtk_name_(FILE *f, const char *name, int k)
{
    int n = 0;
    for (; name && *name && n < 200; name++, n++) {
        unsigned char c = (unsigned char)*name;
        fputc(c <= 0x20 || c == 0x7F ? '_' : c, f);
    }
    if (n == 0) fprintf(f, "scalar%d", k);
}

static inline void sup_vtk_scalars_(FILE *f, const char *name, int k,
                                    const double *v, long long n)
{
    long long i;
    fputs("SCALARS ", f);
    sup_vtk_name_(f, name, k);
    fputs(" double 1\nLOOKUP_TABLE default\n", f);
    for (i = 0; i < n; i++)
        sup_vtk_num_(f, v[i], (i % 6 == 5 || i == n - 1) ? '\n' : ' ');
}

static inline int sup_vtk_finish_(FILE *f, const char *path, int rc)
{
    int saved = errno;
    if (fclose(f) != 0 && rc == 0) {
        rc = -1;
        saved = errno;
    }
    if (rc != 0) {
        remove(path);
        errno = saved ? saved : EIO;
    }
    return rc;
}

/* ------------------------------------------------------------ particles */

static inline int sup_vtk_particles_check_(int n, const double *x, const double *y,
                                           int nscalars,
                                           const double *const *scalars,
                                           int nlinks, const int *link_i,
                                           const int *link_j)
{
    int i, k;
    if (n < 0 || nscalars < 0 || nlinks < 0 || (n > 0 && (!x || !y)) ||
        (nscalars > 0 && !scalars) || (nlinks > 0 && (!link_i || !link_j)))
        return -1;
    for (k = 0; k < nscalars; k++)
        if (n > 0 && !scalars[k]) return -1;
    for (i = 0; i < nlinks; i++)
        if (link_i[i] < 0 || link_i[i] >= n || link_j[i] < 0 || link_j[i] >= n)
            return -1;
    return 0;
}

/* Particle set to stream f. x, y: n positions; radius: n radii or NULL
 * (no "radius" array); names/scalars: nscalars named arrays of n values
 * (may be NULL when nscalars == 0); link_i/link_j: nlinks pairs of
 * particle indices in [0, n), drawn as line cells (may be NULL when
 * nlinks == 0). */
static inline int sup_vtk_particles_fp(FILE *f, const char *title, int n,
                                       const double *x, const double *y,
                                       const double *radius, int nscalars,
                                       const char *const *names,
                                       const double *const *scalars, int nlinks,
                                       const int *link_i, const int *link_j)
{
    int i, k;
    if (!f || sup_vtk_particles_check_(n, x, y, nscalars, scalars, nlinks,
                                       link_i, link_j) != 0) {
        errno = EINVAL;
        return -1;
    }
    sup_vtk_header_(f, title);
    fprintf(f, "DATASET POLYDATA\nPOINTS %d double\n", n);
    for (i = 0; i < n; i++) {
        sup_vtk_num_(f, x[i], ' ');
        sup_vtk_num_(f, y[i], ' ');
        fputs("0\n", f);
    }
    fprintf(f, "VERTICES %d %lld\n", n, 2LL * n);
    for (i = 0; i < n; i++) fprintf(f, "1 %d\n", i);
    if (nlinks > 0) {
        fprintf(f, "LINES %d %lld\n", nlinks, 3LL * nlinks);
        for (i = 0; i < nlinks; i++) fprintf(f, "2 %d %d\n", link_i[i], link_j[i]);
    }
    if (n > 0 && (radius || nscalars > 0)) {
        fprintf(f, "POINT_DATA %d\n", n);
        if (radius) sup_vtk_scalars_(f, "radius", 0, radius, n);
        for (k = 0; k < nscalars; k++)
            sup_vtk_scalars_(f, names ? names[k] : NULL, k, scalars[k], n);
    }
    return ferror(f) ? -1 : 0;
}

/* Same, to the file path (created or truncated). */
static inline int sup_vtk_particles(const char *path, const char *title, int n,
                                    const double *x, const double *y,
                                    const double *radius, int nscalars,
                                    const char *const *names,
                                    const double *const *scalars, int nlinks,
                                    const int *link_i, const int *link_j)
{
    FILE *f;
    int rc;
    if (!path || sup_vtk_particles_check_(n, x, y, nscalars, scalars, nlinks,
                                          link_i, link_j) != 0) {
        errno = EINVAL;
        return -1;
    }
    f = fopen(path, "w");
    if (!f) return -1;
    errno = 0;
    rc = sup_vtk_particles_fp(f, title, n, x, y, radius, nscalars, names,
                              scalars, nlinks, link_i, link_j);
    return sup_vtk_finish_(f, path, rc);
}

/* ----------------------------------------------------------------- grid */

static inline int sup_vtk_grid_check_(int nx, int ny, double x0, double y0,
                                      double dx, int nscalars,
                                      const double *const *scalars)
{
    int k;
    if (nx < 1 || ny < 1 || nx == 0x7FFFFFFF || ny == 0x7FFFFFFF ||
        !(dx > 0.0) || !isfinite(dx) || !isfinite(x0) || !isfinite(y0) ||
        nscalars < 0 || (nscalars > 0 && !scalars))
        return -1;
    for (k = 0; k < nscalars; k++)
        if (!scalars[k]) return -1;
    return 0;
}

/* Regular nx x ny lattice of square cells of side dx; cell (i, j) covers
 * [x0 + i*dx, x0 + (i+1)*dx] x [y0 + j*dx, y0 + (j+1)*dx] (so x0, y0 is
 * the outer corner of the grid, not a site centre). scalars[k][i + nx*j]
 * is the value of array names[k] in cell (i, j) (x index fastest). */
static inline int sup_vtk_grid_fp(FILE *f, const char *title, int nx, int ny,
                                  double x0, double y0, double dx, int nscalars,
                                  const char *const *names,
                                  const double *const *scalars)
{
    int k;
    long long ncell = (long long)nx * ny;
    if (!f || sup_vtk_grid_check_(nx, ny, x0, y0, dx, nscalars, scalars) != 0) {
        errno = EINVAL;
        return -1;
    }

    sup_vtk_header_(f, title);
    fprintf(f, "DATASET STRUCTURED_POINTS\nDIMENSIONS %d %d 1\n", nx + 1, ny + 1);
    fputs("ORIGIN ", f);
    sup_vtk_num_(f, x0, ' ');
    sup_vtk_num_(f, y0, ' ');
    fputs("0\nSPACING ", f);
    sup_vtk_num_(f, dx, ' ');
    sup_vtk_num_(f, dx, ' ');
    fputs("1\n", f);
    if (nscalars > 0) {
        fprintf(f, "CELL_DATA %lld\n", ncell);
        for (k = 0; k < nscalars; k++)
            sup_vtk_scalars_(f, names ? names[k] : NULL, k, scalars[k], ncell);
    }
    return ferror(f) ? -1 : 0;
}

/* Same, to the file path (created or truncated). */
static inline int sup_vtk_grid(const char *path, const char *title, int nx,
                               int ny, double x0, double y0, double dx,
                               int nscalars, const char *const *names,
                               const double *const *scalars)
{
    FILE *f;
    int rc;
    if (!path || sup_vtk_grid_check_(nx, ny, x0, y0, dx, nscalars, scalars) != 0) {
        errno = EINVAL;
        return -1;
    }
    f = fopen(path, "w");
    if (!f) return -1;
    errno = 0;
    rc = sup_vtk_grid_fp(f, title, nx, ny, x0, y0, dx, nscalars, names, scalars);
    return sup_vtk_finish_(f, path, rc);
}

#endif /* SUP_VTK_H */
