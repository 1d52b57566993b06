/* vtk.h - VTK writers readable by ParaView and VisIt: XML files with
 *         appended raw binary data (.vtu, .vti, and the .pvd time series
 *         that collects them), and legacy ASCII files ("DataFile Version
 *         3.0", .vtk).
 *
 * Part of the coaldiff example support code. Self-contained: needs only
 * libc and libm; no POSIX features. C99 and C++11. Nothing is allocated.
 *
 * XML (VTK's "XML file formats", VTK 9 readers and ParaView >= 5.0):
 *   sup_vtk_array sup_vtk_scalar(name, type, values)
 *   sup_vtk_array sup_vtk_vector(name, type, x, y, z)
 *       describe one array of n values (scalar) or n 3-vectors given as
 *       three component arrays (struct of arrays; a NULL component is 0,
 *       so a 2D velocity is (vx, vy, NULL), a 2D spin (NULL, NULL, omega);
 *       at least one component given). type: SUP_VTK_F64 (double),
 *       SUP_VTK_F32 (float), SUP_VTK_I32 (int), SUP_VTK_U8 (unsigned char).
 *   int sup_vtu_points(path, title, n, x, y, z, narrays, arrays)
 *       UnstructuredGrid: points (x, y, z; z NULL: 0), one VTK_VERTEX cell
 *       per point, PointData "id" (Int32, 0..n-1) and the arrays (n each).
 *   int sup_vtu_lines(path, title, n, x, y, z, nlines, li, lj, narrays, arrays)
 *       UnstructuredGrid: the same points, one VTK_LINE cell per pair
 *       (li[k], lj[k]), CellData "id" (Int32, 0..nlines-1) and the arrays
 *       (nlines each).
 *   int sup_vti_cells(path, title, nx, ny, x0, y0, dx, narrays, arrays)
 *       ImageData of nx x ny square cells of side dx from the corner (x0, y0),
 *       CellData arrays of nx*ny values, x index fastest.
 *   int sup_vti_cells3d(path, title, nx, ny, nz, x0, y0, z0, dx, narrays, arrays)
 *       the same in 3D: nx x ny x nz cubic cells from the corner (x0, y0, z0),
 *       CellData arrays of nx*ny*nz values, x index fastest, then y, then z.
 *   int sup_pvd_write(path, nframes, times, nparts, stems, exts)
 *       Collection: frame k, part p is the file "<stems[p]>_%04d.<exts[p]>"
 *       (k) beside the .pvd, at time times[k]. ParaView opens the .pvd as
 *       one time series (parts as blocks of a multiblock data set).
 *   int sup_vtk_snapshot(dir, stem, t, n, x, y, radius, nscalars, names,
 *                        scalars, nlinks, link_i, link_j, path, path_cap)
 *       sup_vtk_particles' arguments as one XML snapshot: stem_particles_0000.vtu,
 *       stem_links_0000.vtu (when nlinks > 0) and stem.pvd at time t.
 *
 *   Layout of every .vtu/.vti: an XML header (<VTKFile ... version="1.0"
 *   byte_order="LittleEndian" header_type="UInt64">, the title in an XML
 *   comment, every DataArray format="appended" with its offset), then
 *   <AppendedData encoding="raw">, a '_' and the blocks one after another:
 *   each an 8-byte little-endian byte count, then the values,
 *   little-endian whatever the host's byte order (bytes are assembled
 *   by shifts, never by copying host memory), components interleaved.
 *   A block's offset counts from the byte after the '_'; offset(k+1) =
 *   offset(k) + 8 + bytes(k). Order: points (Float64 x 3), then for .vtu
 *   connectivity (Int32), offsets (Int32), types (UInt8), then "id", then
 *   the arrays in the order given. Non-finite values are written as they
 *   are (IEEE 754 bits).
 *
 * Legacy ASCII:
 *   int sup_vtk_particles(path, title, n, x, y, radius,
 *                         nscalars, names, scalars, nlinks, link_i, link_j)
 *       POLYDATA: points (x, y, 0), one vertex per particle, one line per
 *       link, POINT_DATA "radius" plus each named scalar.
 *   int sup_vtk_grid(path, title, nx, ny, x0, y0, dx, nscalars, names, scalars)
 *       STRUCTURED_POINTS, one CELL per lattice site, CELL_DATA scalars.
 *   int sup_vtk_particles_fp(f, ...), sup_vtk_grid_fp(f, ...),
 *   sup_vtu_points_fp, sup_vtu_lines_fp, sup_vti_cells_fp, sup_vti_cells3d_fp, sup_pvd_write_fp
 *       the same, written to an open stream (not closed; binary for XML).
 *
 * All return 0, or -1 with errno set (EINVAL for bad arguments, in which
 * case nothing is written; otherwise the error of the failing call). The
 * path variants remove a partly written file.
 *
 * Legacy arrays: scalars[k] is a const double array for names[k]; declare
 * them as `const char *names[]` and `const double *scalars[]` to pass them
 * without casts in C. Names are made VTK-safe (whitespace and control
 * characters become '_'; in XML also < > & " and '). Legacy values are
 * written with 12 significant digits.
 * Non-finite values are NOT written as "nan"/"inf" in legacy files (the
 * legacy reader of VTK 9.1, as in ParaView 5.10, then drops the file's
 * arrays, and other versions differ): NaN becomes SUP_VTK_NAN
 * (default -1e30) and +-inf becomes +-SUP_VTK_INF (default 1e300);
 * threshold them away in ParaView. ParaView: in a particle file use a
 * "Glyph" filter (glyph type Sphere, scale array "radius", scale factor 2 =
 * diameter) or "Point Gaussian" to see discs; "Extract Surface" then
 * "Tube" on a lines file; "Slice" or the Surface representation of a
 * .vti (colour by a cell array; "Cell Data to Point Data" then "Glyph" or
 * "Stream Tracer" for the velocity vectors).
 *
 * Names ending in '_' are internal.
 */
#ifndef SUP_VTK_H
#define SUP_VTK_H

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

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

/* ------------------------------------------------------------------ XML */

enum { SUP_VTK_F64 = 0, SUP_VTK_F32 = 1, SUP_VTK_I32 = 2, SUP_VTK_U8 = 3 };

typedef struct sup_vtk_array {
    const char *name;
    int type;         /* SUP_VTK_F64, SUP_VTK_F32, SUP_VTK_I32, SUP_VTK_U8 */
    int ncomp;        /* 1 or 3 */
    const void *c[3]; /* component arrays; c[1], c[2] NULL (zeros) allowed for 3 */
} sup_vtk_array;

static inline sup_vtk_array sup_vtk_scalar(const char *name, int type, const void *v)
{
    sup_vtk_array a;
    a.name = name;
    a.type = type;
    a.ncomp = 1;
    a.c[0] = v;
    a.c[1] = NULL;
    a.c[2] = NULL;
    return a;
}

static inline sup_vtk_array sup_vtk_vector(const char *name, int type, const void *x,
                                           const void *y, const void *z)
{
    sup_vtk_array a;
    a.name = name;
    a.type = type;
    a.ncomp = 3;
    a.c[0] = x;
    a.c[1] = y;
    a.c[2] = z;
    return a;
}

/* One appended block: its values come from arrays (kind 0) or are made
 * from the index i: i (1), (i + 1) * k (2, cell offsets), the constant k
 * (3, cell types), li[i], lj[i] interleaved (4, line connectivity). */
typedef struct {
    int kind, type, ncomp, k;
    long long n; /* tuples */
    const void *c[3];
    const int *li, *lj;
} sup_vtk_blk_;

static inline int sup_vtk_tsize_(int type)
{
    return type == SUP_VTK_F64 ? 8 : type == SUP_VTK_U8 ? 1 : 4;
}

static inline const char *sup_vtk_tname_(int type)
{
    return type == SUP_VTK_F64 ? "Float64" : type == SUP_VTK_F32 ? "Float32"
         : type == SUP_VTK_I32 ? "Int32" : "UInt8";
}

static inline unsigned long long sup_vtk_blk_bytes_(const sup_vtk_blk_ *b)
{
    return (unsigned long long)b->n * (unsigned long long)b->ncomp *
           (unsigned long long)sup_vtk_tsize_(b->type);
}

/* Component j of tuple i of b as the bits of its file type. */
static inline uint64_t sup_vtk_bits_(const sup_vtk_blk_ *b, long long i, int j)
{
    int64_t iv = 0;
    if (b->kind == 0) {
        const void *p = b->c[j];
        if (!p) iv = 0;
        else if (b->type == SUP_VTK_F64) {
            uint64_t u;
            double v = ((const double *)p)[i];
            memcpy(&u, &v, 8);
            return u;
        } else if (b->type == SUP_VTK_F32) {
            uint32_t u;
            float v = ((const float *)p)[i];
            memcpy(&u, &v, 4);
            return u;
        } else if (b->type == SUP_VTK_I32) iv = ((const int *)p)[i];
        else iv = ((const unsigned char *)p)[i];
    } else if (b->kind == 1) iv = i;
    else if (b->kind == 2) iv = (i + 1) * b->k;
    else if (b->kind == 3) iv = b->k;
    else iv = j == 0 ? b->li[i] : b->lj[i];
    if (b->type == SUP_VTK_F64 || b->type == SUP_VTK_F32) { /* zero components */
        return 0;
    }
    return (uint64_t)iv;
}

static inline void sup_vtk_le_(unsigned char *o, uint64_t v, int nbytes)
{
    int k;
    for (k = 0; k < nbytes; k++) o[k] = (unsigned char)(v >> (8 * k));
}

static inline void sup_vtk_blk_write_(FILE *f, const sup_vtk_blk_ *b)
{
    unsigned char buf[4096];
    size_t nb = 0;
    int ts = sup_vtk_tsize_(b->type), j;
    long long i;
    sup_vtk_le_(buf, (uint64_t)sup_vtk_blk_bytes_(b), 8);
    fwrite(buf, 1, 8, f);
    for (i = 0; i < b->n; i++)
        for (j = 0; j < b->ncomp; j++) {
            if (nb + 8 > sizeof buf) {
                fwrite(buf, 1, nb, f);
                nb = 0;
            }
            sup_vtk_le_(buf + nb, sup_vtk_bits_(b, i, j), ts);
            nb += (size_t)ts;
        }
    if (nb) fwrite(buf, 1, nb, f);
}

/* XML-safe name (no markup characters, no blanks, at most 200 chars). */
static inline void sup_vtk_xname_(FILE *f, const char *name, int k)
{
    int n = 0;
    for (; name && *name && n < 200; name++, n++) {
        unsigned char c = (unsigned char)*name;
        fputc(c <= 0x20 || c == 0x7F || c == '<' || c == '>' || c == '&' || c == '"' ||
              c == '\'' ? '_' : c, f);
    }
    if (n == 0) fprintf(f, "array%d", k);
}

static inline void sup_vtk_xdouble_(FILE *f, double v)
{
    fprintf(f, "%.17g", v);
}

/* The XML comment with the title ("--" cannot appear inside one). */
static inline void sup_vtk_xtitle_(FILE *f, const char *title)
{
    int n = 0;
    char last = ' ';
    fputs("  <!-- ", f);
    for (; title && *title && n < 255; title++, n++) {
        char c = (unsigned char)*title < 0x20 ? ' ' : *title;
        if (c == '-' && last == '-') c = ' ';
        fputc(c, f);
        last = c;
    }
    if (n == 0) fputs("coaldiff", f);
    fputs(" -->\n", f);
}

static inline void sup_vtk_xarray_(FILE *f, const char *name, int k, const sup_vtk_blk_ *b,
                                   unsigned long long *off)
{
    fprintf(f, "        <DataArray type=\"%s\"", sup_vtk_tname_(b->type));
    if (name) {
        fputs(" Name=\"", f);
        sup_vtk_xname_(f, name, k);
        fputc('"', f);
    }
    if (b->ncomp != 1) fprintf(f, " NumberOfComponents=\"%d\"", b->ncomp);
    fprintf(f, " format=\"appended\" offset=\"%llu\"/>\n", *off);
    *off += 8 + sup_vtk_blk_bytes_(b);
}

static inline int sup_vtk_arrays_check_(long long n, int narrays, const sup_vtk_array *a)
{
    int k, j;
    if (narrays < 0 || (narrays > 0 && !a)) return -1;
    for (k = 0; k < narrays; k++) {
        if ((a[k].ncomp != 1 && a[k].ncomp != 3) || a[k].type < SUP_VTK_F64 ||
            a[k].type > SUP_VTK_U8 || (n > 0 && !a[k].c[0] && !a[k].c[1] && !a[k].c[2]))
            return -1;
        for (j = a[k].ncomp; j < 3; j++)
            if (a[k].c[j]) return -1;
    }
    return 0;
}

static inline sup_vtk_blk_ sup_vtk_blk_of_(const sup_vtk_array *a, long long n)
{
    sup_vtk_blk_ b;
    memset(&b, 0, sizeof b);
    b.type = a->type;
    b.ncomp = a->ncomp;
    b.n = n;
    b.c[0] = a->c[0];
    b.c[1] = a->c[1];
    b.c[2] = a->c[2];
    return b;
}

static inline void sup_vtk_xbegin_(FILE *f, const char *type, const char *title)
{
    fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"%s\" version=\"1.0\" "
               "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n", type);
    sup_vtk_xtitle_(f, title);
}

/* The data arrays' headers of one attribute section, then the section's
 * blocks go to blk[] (count *nb). ids: a first "id" array 0..n-1. */
static inline void sup_vtk_xsection_(FILE *f, const char *tag, long long n, int ids,
                                     int narrays, const sup_vtk_array *a,
                                     sup_vtk_blk_ *idb, unsigned long long *off)
{
    int k;
    if (!ids && narrays == 0) return;
    fprintf(f, "      <%s>\n", tag);
    if (ids) {
        memset(idb, 0, sizeof *idb);
        idb->kind = 1;
        idb->type = SUP_VTK_I32;
        idb->ncomp = 1;
        idb->n = n;
        sup_vtk_xarray_(f, "id", 0, idb, off);
    }
    for (k = 0; k < narrays; k++) {
        sup_vtk_blk_ b = sup_vtk_blk_of_(&a[k], n);
        sup_vtk_xarray_(f, a[k].name, k, &b, off);
    }
    fprintf(f, "      </%s>\n", tag);
}

static inline void sup_vtk_xblocks_(FILE *f, long long n, int ids, int narrays,
                                    const sup_vtk_array *a, const sup_vtk_blk_ *idb)
{
    int k;
    if (ids) sup_vtk_blk_write_(f, idb);
    for (k = 0; k < narrays; k++) {
        sup_vtk_blk_ b = sup_vtk_blk_of_(&a[k], n);
        sup_vtk_blk_write_(f, &b);
    }
}

/* Points and cells of an UnstructuredGrid: nlines < 0 makes one vertex per
 * point, else one line per pair. */
static inline int sup_vtu_fp_(FILE *f, const char *title, int n, const double *x,
                              const double *y, const double *z, int nlines,
                              const int *li, const int *lj, int narrays,
                              const sup_vtk_array *a)
{
    sup_vtk_blk_ pts, conn, flat, offs, types, idb;
    unsigned long long off = 0;
    long long ncell = nlines < 0 ? n : nlines;
    int i;
    if (!f || n < 0 || n > 0x3FFFFFFF || nlines > 0x3FFFFFFF || (n > 0 && (!x || !y)) ||
        (nlines > 0 && (!li || !lj)) ||
        sup_vtk_arrays_check_(ncell, narrays, a) != 0) {
        errno = EINVAL;
        return -1;
    }
    for (i = 0; i < nlines; i++)
        if (li[i] < 0 || li[i] >= n || lj[i] < 0 || lj[i] >= n) {
            errno = EINVAL;
            return -1;
        }
    memset(&pts, 0, sizeof pts);
    pts.type = SUP_VTK_F64;
    pts.ncomp = 3;
    pts.n = n;
    pts.c[0] = x;
    pts.c[1] = y;
    pts.c[2] = z;
    memset(&conn, 0, sizeof conn);
    conn.type = SUP_VTK_I32;
    conn.n = ncell;
    if (nlines < 0) {
        conn.kind = 1;
        conn.ncomp = 1;
    } else {
        conn.kind = 4;
        conn.ncomp = 2;
        conn.li = li;
        conn.lj = lj;
    }
    memset(&offs, 0, sizeof offs);
    offs.kind = 2;
    offs.type = SUP_VTK_I32;
    offs.ncomp = 1;
    offs.n = ncell;
    offs.k = nlines < 0 ? 1 : 2;
    memset(&types, 0, sizeof types);
    types.kind = 3;
    types.type = SUP_VTK_U8;
    types.ncomp = 1;
    types.n = ncell;
    types.k = nlines < 0 ? 1 : 3; /* VTK_VERTEX, VTK_LINE */

    sup_vtk_xbegin_(f, "UnstructuredGrid", title);
    fprintf(f, "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"%d\" NumberOfCells=\"%lld\">\n",
            n, ncell);
    fputs("      <Points>\n", f);
    sup_vtk_xarray_(f, "Points", 0, &pts, &off);
    fputs("      </Points>\n      <Cells>\n", f);
    flat = conn; /* the file's array is flat: its header has one component */
    flat.ncomp = 1;
    flat.n = ncell * conn.ncomp;
    sup_vtk_xarray_(f, "connectivity", 0, &flat, &off);
    sup_vtk_xarray_(f, "offsets", 0, &offs, &off);
    sup_vtk_xarray_(f, "types", 0, &types, &off);
    fputs("      </Cells>\n", f);
    sup_vtk_xsection_(f, nlines < 0 ? "PointData" : "CellData", ncell, 1, narrays, a, &idb, &off);
    fputs("    </Piece>\n  </UnstructuredGrid>\n  <AppendedData encoding=\"raw\">\n   _", f);
    sup_vtk_blk_write_(f, &pts);
    sup_vtk_blk_write_(f, &conn);
    sup_vtk_blk_write_(f, &offs);
    sup_vtk_blk_write_(f, &types);
    sup_vtk_xblocks_(f, ncell, 1, narrays, a, &idb);
    fputs("\n  </AppendedData>\n</VTKFile>\n", f);
    return ferror(f) ? -1 : 0;
}

static inline int sup_vtu_points_fp(FILE *f, const char *title, int n, const double *x,
                                    const double *y, const double *z, int narrays,
                                    const sup_vtk_array *arrays)
{
    return sup_vtu_fp_(f, title, n, x, y, z, -1, NULL, NULL, narrays, arrays);
}

static inline int sup_vtu_lines_fp(FILE *f, const char *title, int n, const double *x,
                                   const double *y, const double *z, int nlines,
                                   const int *li, const int *lj, int narrays,
                                   const sup_vtk_array *arrays)
{
    if (nlines < 0) {
        errno = EINVAL;
        return -1;
    }
    return sup_vtu_fp_(f, title, n, x, y, z, nlines, li, lj, narrays, arrays);
}

static inline int sup_vti_cells_fp(FILE *f, const char *title, int nx, int ny, double x0,
                                   double y0, double dx, int narrays,
                                   const sup_vtk_array *arrays)
{
    unsigned long long off = 0;
    long long ncell = (long long)nx * ny;
    sup_vtk_blk_ unused;
    if (!f || sup_vtk_grid_check_(nx, ny, x0, y0, dx, 0, NULL) != 0 ||
        sup_vtk_arrays_check_(ncell, narrays, arrays) != 0) {
        errno = EINVAL;
        return -1;
    }
    sup_vtk_xbegin_(f, "ImageData", title);
    fprintf(f, "  <ImageData WholeExtent=\"0 %d 0 %d 0 0\" Origin=\"", nx, ny);
    sup_vtk_xdouble_(f, x0);
    fputc(' ', f);
    sup_vtk_xdouble_(f, y0);
    fputs(" 0\" Spacing=\"", f);
    sup_vtk_xdouble_(f, dx);
    fputc(' ', f);
    sup_vtk_xdouble_(f, dx);
    fprintf(f, " 1\">\n    <Piece Extent=\"0 %d 0 %d 0 0\">\n", nx, ny);
    sup_vtk_xsection_(f, "CellData", ncell, 0, narrays, arrays, &unused, &off);
    fputs("    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _", f);
    sup_vtk_xblocks_(f, ncell, 0, narrays, arrays, &unused);
    fputs("\n  </AppendedData>\n</VTKFile>\n", f);
    return ferror(f) ? -1 : 0;
}

static inline int sup_vti_cells3d_fp(FILE *f, const char *title, int nx, int ny, int nz,
                                     double x0, double y0, double z0, double dx, int narrays,
                                     const sup_vtk_array *arrays)
{
    unsigned long long off = 0;
    long long ncell = (long long)nx * ny * (nz > 0 ? nz : 0);
    sup_vtk_blk_ unused;
    double o[3];
    int a;
    if (!f || sup_vtk_grid_check_(nx, ny, x0, y0, dx, 0, NULL) != 0 || nz < 1 ||
        nz == 0x7FFFFFFF || !isfinite(z0) || (long long)nx * ny > 0x7FFFFFFFFFFFFFFFLL / nz ||
        sup_vtk_arrays_check_(ncell, narrays, arrays) != 0) {
        errno = EINVAL;
        return -1;
    }
    o[0] = x0; o[1] = y0; o[2] = z0;
    sup_vtk_xbegin_(f, "ImageData", title);
    fprintf(f, "  <ImageData WholeExtent=\"0 %d 0 %d 0 %d\" Origin=\"", nx, ny, nz);
    for (a = 0; a < 3; a++) {
        if (a) fputc(' ', f);
        sup_vtk_xdouble_(f, o[a]);
    }
    fputs("\" Spacing=\"", f);
    for (a = 0; a < 3; a++) {
        if (a) fputc(' ', f);
        sup_vtk_xdouble_(f, dx);
    }
    fprintf(f, "\">\n    <Piece Extent=\"0 %d 0 %d 0 %d\">\n", nx, ny, nz);
    sup_vtk_xsection_(f, "CellData", ncell, 0, narrays, arrays, &unused, &off);
    fputs("    </Piece>\n  </ImageData>\n  <AppendedData encoding=\"raw\">\n   _", f);
    sup_vtk_xblocks_(f, ncell, 0, narrays, arrays, &unused);
    fputs("\n  </AppendedData>\n</VTKFile>\n", f);
    return ferror(f) ? -1 : 0;
}

static inline int sup_pvd_check_(int nframes, const double *times, int nparts,
                                 const char *const *stems, const char *const *exts)
{
    int k;
    if (nframes < 0 || nframes > 9999 || (nframes > 0 && !times) || nparts < 1 || !stems || !exts)
        return -1;
    for (k = 0; k < nparts; k++)
        if (!stems[k] || !exts[k] || strpbrk(stems[k], "<>&\"'") || strpbrk(exts[k], "<>&\"'"))
            return -1;
    for (k = 0; k < nframes; k++)
        if (!isfinite(times[k])) return -1;
    return 0;
}

static inline int sup_pvd_write_fp(FILE *f, int nframes, const double *times, int nparts,
                                   const char *const *stems, const char *const *exts)
{
    int k, p;
    if (!f || sup_pvd_check_(nframes, times, nparts, stems, exts) != 0) {
        errno = EINVAL;
        return -1;
    }
    fputs("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
          "byte_order=\"LittleEndian\">\n  <Collection>\n", f);
    for (k = 0; k < nframes; k++)
        for (p = 0; p < nparts; p++) {
            fputs("    <DataSet timestep=\"", f);
            sup_vtk_xdouble_(f, times[k]);
            fprintf(f, "\" group=\"\" part=\"%d\" file=\"%s_%04d.%s\"/>\n", p, stems[p], k, exts[p]);
        }
    fputs("  </Collection>\n</VTKFile>\n", f);
    return ferror(f) ? -1 : 0;
}

/* The path variants: open (binary), write, close; a failed write removes the file. */
#define SUP_VTK_PATH_BODY_(check, call)                                                            \
    FILE *f;                                                                                       \
    int rc;                                                                                        \
    if (!path || (check)) {                                                                        \
        errno = EINVAL;                                                                            \
        return -1;                                                                                 \
    }                                                                                              \
    f = fopen(path, "wb");                                                                         \
    if (!f) return -1;                                                                             \
    errno = 0;                                                                                     \
    rc = (call);                                                                                   \
    return sup_vtk_finish_(f, path, rc);

static inline int sup_vtu_points(const char *path, const char *title, int n, const double *x,
                                 const double *y, const double *z, int narrays,
                                 const sup_vtk_array *arrays)
{
    SUP_VTK_PATH_BODY_(n < 0 || (n > 0 && (!x || !y)) ||
                           sup_vtk_arrays_check_(n, narrays, arrays) != 0,
                       sup_vtu_points_fp(f, title, n, x, y, z, narrays, arrays))
}

static inline int sup_vtu_lines(const char *path, const char *title, int n, const double *x,
                                const double *y, const double *z, int nlines, const int *li,
                                const int *lj, int narrays, const sup_vtk_array *arrays)
{
    SUP_VTK_PATH_BODY_(n < 0 || nlines < 0 || (n > 0 && (!x || !y)) ||
                           (nlines > 0 && (!li || !lj)) ||
                           sup_vtk_particles_check_(n, x, y, 0, NULL, nlines, li, lj) != 0 ||
                           sup_vtk_arrays_check_(nlines, narrays, arrays) != 0,
                       sup_vtu_lines_fp(f, title, n, x, y, z, nlines, li, lj, narrays, arrays))
}

static inline int sup_vti_cells(const char *path, const char *title, int nx, int ny, double x0,
                                double y0, double dx, int narrays, const sup_vtk_array *arrays)
{
    SUP_VTK_PATH_BODY_(sup_vtk_grid_check_(nx, ny, x0, y0, dx, 0, NULL) != 0 ||
                           sup_vtk_arrays_check_((long long)nx * ny, narrays, arrays) != 0,
                       sup_vti_cells_fp(f, title, nx, ny, x0, y0, dx, narrays, arrays))
}

static inline int sup_vti_cells3d(const char *path, const char *title, int nx, int ny, int nz,
                                  double x0, double y0, double z0, double dx, int narrays,
                                  const sup_vtk_array *arrays)
{
    SUP_VTK_PATH_BODY_(sup_vtk_grid_check_(nx, ny, x0, y0, dx, 0, NULL) != 0 || nz < 1 ||
                           !isfinite(z0),
                       sup_vti_cells3d_fp(f, title, nx, ny, nz, x0, y0, z0, dx, narrays, arrays))
}

static inline int sup_pvd_write(const char *path, int nframes, const double *times, int nparts,
                                const char *const *stems, const char *const *exts)
{
    SUP_VTK_PATH_BODY_(sup_pvd_check_(nframes, times, nparts, stems, exts) != 0,
                       sup_pvd_write_fp(f, nframes, times, nparts, stems, exts))
}

/* One XML snapshot of a particle set, the legacy writer's arguments with a
 * folder, a file stem and a time: <dir>/<stem>_particles_0000.vtu (points,
 * "id", "radius" when radius is not NULL, the named double scalars),
 * <dir>/<stem>_links_0000.vtu when nlinks > 0 (VTK_LINE cells, "id") and
 * <dir>/<stem>.pvd naming them at time t. path (path_cap >= 1024 bytes)
 * receives the name of the last file written or tried. 0, or -1 with errno
 * set; a file that failed is removed, and the files after it are not
 * written. */
static inline int sup_vtk_snapshot(const char *dir, const char *stem, double t, int n,
                                   const double *x, const double *y, const double *radius,
                                   int nscalars, const char *const *names,
                                   const double *const *scalars, int nlinks,
                                   const int *link_i, const int *link_j, char *path,
                                   size_t path_cap)
{
    char title[256], part[2][300];
    const char *stems[2], *exts[2] = {"vtu", "vtu"};
    sup_vtk_array a[16];
    int k, na = 0;
    if (!dir || !stem || !path || path_cap < 1024 || !isfinite(t) || nscalars > 15 ||
        strlen(dir) + strlen(stem) > 900 ||
        sup_vtk_particles_check_(n, x, y, nscalars, scalars, nlinks, link_i, link_j) != 0) {
        errno = EINVAL;
        return -1;
    }
    if (radius) a[na++] = sup_vtk_scalar("radius", SUP_VTK_F64, radius);
    for (k = 0; k < nscalars; k++)
        a[na++] = sup_vtk_scalar(names ? names[k] : NULL, SUP_VTK_F64, scalars[k]);
    snprintf(title, sizeof title, "coaldiff %s, t = %.17g", stem, t);
    snprintf(part[0], sizeof part[0], "%s_particles", stem);
    snprintf(part[1], sizeof part[1], "%s_links", stem);
    stems[0] = part[0];
    stems[1] = part[1];
    snprintf(path, path_cap, "%s/%s_0000.vtu", dir, part[0]);
    if (sup_vtu_points(path, title, n, x, y, NULL, na, a) != 0) return -1;
    if (nlinks > 0) {
        snprintf(path, path_cap, "%s/%s_0000.vtu", dir, part[1]);
        if (sup_vtu_lines(path, title, n, x, y, NULL, nlinks, link_i, link_j, 0, NULL) != 0)
            return -1;
    }
    snprintf(path, path_cap, "%s/%s.pvd", dir, stem);
    return sup_pvd_write(path, 1, &t, nlinks > 0 ? 2 : 1, stems, exts);
}

#undef SUP_VTK_PATH_BODY_

#endif /* SUP_VTK_H */
