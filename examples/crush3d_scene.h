/* crush3d_scene.h - the bonded cylindrical core of examples/crush3d.c: a
   random dense polydisperse packing of spheres (dem_random_pack3d) cut to a
   cylinder of diameter : height 1 : 2 (dem_cut_cylinder3d), its Laguerre
   cells (coaldiff.h, clipped by the core's outline), a bond (dem.h, Wang et
   al.'s rotational bond) on every face two cells share, two velocity-driven
   platens, and gas diffusing along the intact bonds with the conductances of
   the cells (D_m A / d per face) and desorbing through every face with no
   intact bond behind it (the outer surface from the start, D_m A_b / h_b to
   c = 0; both sides of a bond that breaks, D_m A / h_i and D_m A / h_j).
   Or the spheres of a geometry file (c3_load: coaldiff's format or GenGeo's,
   3D), with the file's bonds when it lists any (c3_cells_file_bonds: the
   faces no bond crosses open from the start).
   crush3d.c documents the parameters and why; this file holds the code that
   builds and steps the scene. The includer includes coaldiff.h, dem.h and
   support/{progress.h, geometry.h, checkpoint.h} first (cells_scene.h needs
   the first four; c3_load takes the file's CRC-32 from checkpoint.h). */
#ifndef CRUSH3D_SCENE_H
#define CRUSH3D_SCENE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cells_scene.h"
#include "support/checkpoint.h" /* sup_crc32: the geometry file's CRC */

#ifndef PI
#define PI 3.14159265358979323846
#endif

/* What the scene needs of the options (crush3d.c documents each). */
typedef struct c3_params {
    int n;                     /* spheres wanted in the core (about) */
    double r_min, r_max;       /* radius range, m */
    int seed;                  /* the packing's and the strengths' seed */
    double speed;              /* each platen, m/s */
    double kn;                 /* bond and contact normal stiffness, N/m */
    double tensile, shear;     /* mean bond strengths, Pa */
    double spread;             /* strength factor uniform in [1 - spread, 1 + spread) */
    double damping;            /* local damping */
    double dm;                 /* D_m, m^2/s */
    double facet;              /* the outline polygon's side, in mean radii */
    const char *geometry;      /* the core from this geometry file ("" or NULL: packed) */
    const char *name;          /* program name for messages */
} c3_params;

typedef struct c3_scene {
    int np, nb, cap;
    /* mechanics */
    double *x, *y, *z, *vx, *vy, *vz, *qw, *qx, *qy, *qz, *wx, *wy, *wz, *fx, *fy, *fz, *tx, *ty, *tz;
    double *rad, *mass, *inert, *rest, *frame, *strength, *utx, *uty, *utz;
    unsigned char *broken;
    int *li, *lj, *ci, *cj, *cb, *blist;
    double wpx[2], wpy[2], wpz[2], wnx[2], wny[2], wnz[2], wvx[2], wvy[2], wvz[2], wfx[2], wfy[2], wfz[2];
    void *dem_work;
    dem_system3d s;
    /* diffusion: per sphere c, cell volume, k_env, c_env, the intact
       sample's k_surface, role, intact bonds; per bond g, face area, the two
       opening conductances */
    double *c, *measure, *kenv, *cenv, *ksurf, *g, *face, *open_i, *open_j;
    unsigned char *role;
    int *nbonds;
    void *cd_work;
    cd_system d, dref;        /* the crushed core and the unloaded reference */
    cd_exposure exp;
    double *c_ref, *kenv_ref, *g_ref;
    unsigned char *role_ref;
    /* geometry: the axis, the outline's radius (the cells' clipping), its
       z range (the platens' starting planes), the packing's box */
    double cx, cy, radius, z_lo, z_hi, h0, box[6];
    int n_packed, nplanes;
    double held0, k_surface, pack_seconds, cells_seconds;
    /* a core from a file (c3_load): its bonds (nfb; 0: one per Laguerre face),
       the faces they leave open from the start, the file's length and CRC-32,
       whether it gave the axis */
    int nfb, *fbi, *fbj, n_open_faces, axis_from_file, file_format;
    int box_core;              /* 1: a file's core whose section is a rectangle (sect: x0 x1 y0 y1) */
    double sect[4], area;      /* area: the section's, pi R^2 for a cylinder */
    double k_open_faces;
    long file_bytes;
    unsigned long file_crc;
} c3_scene;

/* splitmix64: a small, seeded, portable generator */
static double c3_uniform(unsigned long long *state) {
    unsigned long long q = (*state += 0x9E3779B97F4A7C15ULL);
    q = (q ^ (q >> 30)) * 0xBF58476D1CE4E5B9ULL;
    q = (q ^ (q >> 27)) * 0x94D049BB133111EBULL;
    q ^= q >> 31;
    return (double)(q >> 11) * (1.0 / 9007199254740992.0);
}

static void *c3_alloc(size_t n, size_t size, int *fail) {
    void *p = calloc(n ? n : 1, size);
    if (!p) *fail = 1;
    return p;
}

/* The spheres to pack in the 1 x 1 x 2 box so that about n keep their
   centres in the core (centres at least r_max from the box's sides, every
   centre along the axis: the ends keep the packer's flat wall layers): the
   box's side L from the packing fraction 0.62, the kept share the area
   ratio, three fixed-point rounds. *L_out: the box's side. */
static int c3_packed_count_L(const c3_params *o, double *L_out) {
    double a = o->r_min, b = o->r_max, r3 = a == b ? a * a * a : (b * b * b * b - a * a * a * a) / (4 * (b - a));
    double vs = 4.0 / 3.0 * PI * r3, m = o->n / 0.7, L = 0;
    int k;
    for (k = 0; k < 3; ++k) {
        double R, f;
        L = cbrt(m * vs / (2 * 0.62)); R = 0.5 * L - b;
        f = R > 0 ? PI * R * R / (L * L) : 0.01;
        m = o->n / (f > 0.01 ? f : 0.01);
    }
    if (L_out) *L_out = cbrt(m * vs / (2 * 0.62));
    return (int)ceil(m);
}
static int c3_packed_count(const c3_params *o) { return c3_packed_count_L(o, NULL); }

/* The core's height before packing: the packer's box, 2 L. */
static double c3_height_estimate(const c3_params *o) {
    double L;
    c3_packed_count_L(o, &L);
    return 2 * L;
}

/* The regular polygon of N tangent half-planes about the axis, sides about
   `side` long, n.x <= b in 3D (n_z = 0), circumscribing the circle of
   radius a: 4 reals per plane. */
static double *c3_outline_planes(double cx, double cy, double a, double side, int *N) {
    int k, m = (int)ceil(2 * PI * a / side);
    double *pl;
    if (m < 16) m = 16;
    if (!(pl = (double *)malloc(sizeof(double) * 4 * (size_t)m))) return NULL;
    for (k = 0; k < m; ++k) {
        double nx = cos(2 * PI * k / m), ny = sin(2 * PI * k / m);
        pl[4 * k] = nx; pl[4 * k + 1] = ny; pl[4 * k + 2] = 0; pl[4 * k + 3] = a + nx * cx + ny * cy;
    }
    *N = m;
    return pl;
}

/* The packing, cut to the core: sc->np spheres in sc->x, y, z, rad. */
static int c3_pack(c3_scene *sc, const c3_params *o) {
    dem_pack_spec sp = dem_default_pack_spec();
    dem_cylinder3d cyl = dem_default_cylinder3d();
    int n = c3_packed_count(o), fail = 0, st, kept = 0, nl = 0, *map;
    size_t wb = dem_pack3d_work_bytes(n);
    void *w;
    double t0 = sup_now(), L;
    sp.n = n; sp.r_min = o->r_min; sp.r_max = o->r_max; sp.aspect = 2;
    sp.seed = (unsigned long long)o->seed;
    sc->x = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    sc->y = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    sc->z = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    sc->rad = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    map = (int *)c3_alloc((size_t)n, sizeof(int), &fail);
    w = c3_alloc(wb, 1, &fail);
    if (fail || wb == 0) { free(map); free(w); return DEM_ERR_CAPACITY; }
    /* the packer's long axis (its x) is the core's z */
    st = dem_random_pack3d(&sp, sc->z, sc->y, sc->x, sc->rad, w, wb, sc->box);
    free(w);
    if (st == DEM_OK) {
        double t = sc->box[3]; sc->box[3] = sc->box[5]; sc->box[5] = t; /* lo 0, hi: x, y, z */
        L = sc->box[3];
        cyl.cx = 0.5 * sc->box[3]; cyl.cy = 0.5 * sc->box[4];
        cyl.radius = 0.5 * L - o->r_max;
        /* the sides only: the ends keep the packer's flat wall layers, so the
           platens start on tens of spheres, not on the few that protrude */
        cyl.z0 = 0; cyl.z1 = sc->box[5];
        st = dem_cut_cylinder3d(&cyl, n, sc->x, sc->y, sc->z, 0, NULL, NULL, map, &kept, &nl);
    }
    if (st == DEM_OK) { /* the radii follow the kept spheres (map[old] = new) */
        int i;
        for (i = 0; i < n; ++i)
            if (map[i] >= 0) sc->rad[map[i]] = sc->rad[i];
        sc->np = kept; sc->n_packed = n;
        sc->cx = cyl.cx; sc->cy = cyl.cy;
    }
    free(map);
    sc->pack_seconds = sup_now() - t0;
    return st;
}

/* The file's bonds on the cells' faces (c3_cells' second half for a core
   whose file lists bonds): each bond takes the face its two cells share
   (g = D_m A / d, the two opening conductances; a bond whose cells share no
   face is refused: the two spheres are not neighbours), and every face with
   no bond across it is open from the start, D_m A / h on each side added to
   the outer surface's conductances (ksurf). Frees what c3_cells allocated. */
static int c3_cells_file_bonds(c3_scene *sc, const c3_params *o, cs_cells *cl, double *gp, double *kb, double *planes,
                               double *plane_c, double *cb, double t0) {
    int n = sc->np, nf = cl->np, m = sc->nfb, fail = 0, st = CD_OK, i, k, b, *start, *list;
    unsigned char *used;
    size_t um = (size_t)m;
    start = (int *)c3_alloc((size_t)n + 1, sizeof(int), &fail);
    list = (int *)c3_alloc((size_t)nf, sizeof(int), &fail);
    used = (unsigned char *)c3_alloc((size_t)nf, 1, &fail);
    sc->nb = m;
    sc->li = (int *)c3_alloc(um, sizeof(int), &fail); sc->lj = (int *)c3_alloc(um, sizeof(int), &fail);
    sc->g = (double *)c3_alloc(um, sizeof(double), &fail); sc->face = (double *)c3_alloc(um, sizeof(double), &fail);
    sc->open_i = (double *)c3_alloc(um, sizeof(double), &fail);
    sc->open_j = (double *)c3_alloc(um, sizeof(double), &fail);
    sc->measure = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    sc->ksurf = (double *)c3_alloc((size_t)n, sizeof(double), &fail);
    if (fail) st = CD_ERR_WORK_SIZE;
    /* the faces of area > 0 by their lower sphere (a counting sort) */
    for (k = 0; st == CD_OK && k < nf; ++k)
        if (cl->o.face[k] > 0) start[(cl->pi[k] < cl->pj[k] ? cl->pi[k] : cl->pj[k]) + 1]++;
    for (i = 0; st == CD_OK && i < n; ++i) start[i + 1] += start[i];
    for (k = 0; st == CD_OK && k < nf; ++k)
        if (cl->o.face[k] > 0) list[start[cl->pi[k] < cl->pj[k] ? cl->pi[k] : cl->pj[k]]++] = k;
    for (i = n; st == CD_OK && i > 0; --i) start[i] = start[i - 1];
    if (st == CD_OK) start[0] = 0;
    for (i = 0; st == CD_OK && i < n; ++i) { sc->measure[i] = cl->o.measure[i]; sc->ksurf[i] = kb[i]; sc->k_surface += kb[i]; }
    for (b = 0; st == CD_OK && b < m; ++b) {
        int a = sc->fbi[b], c = sc->fbj[b], lo = a < c ? a : c, hi = a < c ? c : a, e, f = -1;
        double ki = 0, kj = 0;
        for (e = start[lo]; e < start[lo + 1]; ++e)
            if ((cl->pi[list[e]] == hi || cl->pj[list[e]] == hi)) { f = list[e]; break; }
        if (f < 0) {
            double dx = sc->x[c] - sc->x[a], dy = sc->y[c] - sc->y[a], dz = sc->z[c] - sc->z[a];
            fprintf(stderr, "%s: --geometry %s: bond %d joins spheres %d and %d, %.4g m apart (r_i + r_j = %.4g m), "
                    "whose Laguerre cells share no face: the file's bonds must join neighbours\n", o->name,
                    o->geometry, b, a, c, sqrt(dx * dx + dy * dy + dz * dz), sc->rad[a] + sc->rad[c]);
            st = CD_ERR_INVALID_ARGUMENT;
            break;
        }
        used[f] = 1;
        st = cd_cells_opening(&cl->s, &cl->o, f, o->dm, &ki, &kj);
        sc->li[b] = a; sc->lj[b] = c; sc->g[b] = gp[f]; sc->face[b] = cl->o.face[f];
        sc->open_i[b] = cl->pi[f] == a ? ki : kj; sc->open_j[b] = cl->pi[f] == a ? kj : ki;
    }
    for (k = 0; st == CD_OK && k < nf; ++k) { /* the faces no bond crosses: open from the start */
        double ki = 0, kj = 0;
        if (!(cl->o.face[k] > 0) || used[k]) continue;
        if ((st = cd_cells_opening(&cl->s, &cl->o, k, o->dm, &ki, &kj)) != CD_OK) break;
        sc->ksurf[cl->pi[k]] += ki; sc->ksurf[cl->pj[k]] += kj;
        sc->k_open_faces += ki + kj;
        sc->n_open_faces++;
    }
    if (st && st != CD_ERR_INVALID_ARGUMENT) fprintf(stderr, "%s: Laguerre cells: %s\n", o->name, cd_status_message(st));
    sc->cells_seconds = sup_now() - t0;
    cs_cells_free(cl);
    free(planes); free(plane_c); free(gp); free(kb); free(cb); free(start); free(list); free(used);
    return st;
}

/* The spheres within 1% of r_mean of the lowest bottom (end 0) or the
   highest top (end 1): those a platen there touches. */
static int c3_end_count(const c3_scene *sc, int end) {
    double lo = HUGE_VAL, hi = -HUGE_VAL, rm = 0, tol;
    int i, n = 0;
    for (i = 0; i < sc->np; ++i) {
        if (sc->z[i] - sc->rad[i] < lo) lo = sc->z[i] - sc->rad[i];
        if (sc->z[i] + sc->rad[i] > hi) hi = sc->z[i] + sc->rad[i];
        rm += sc->rad[i] / sc->np;
    }
    tol = 0.01 * rm;
    for (i = 0; i < sc->np; ++i) n += end == 0 ? sc->z[i] - sc->rad[i] < lo + tol : sc->z[i] + sc->rad[i] > hi - tol;
    return n;
}

/* The shape of a file's section about the axis (cx, cy): a rectangle
   (sc->box_core; the extents sc->sect) when the extents' area W D is below
   0.9 pi R^2 (R = max (rho + r) about the axis: a circle's extents give
   4 / pi = 1.27 of it, a rectangle's at most 2 / pi = 0.64), else a circle;
   then, in each of C3_SECTORS equal sectors of angle about the axis, some
   sphere must reach 0.6 of the way out to the shape's outline (rho + r
   against R; max(|dx| + r) / half width, (|dy| + r) / half depth for the
   rectangle), or the file is refused as not a core (an L-shaped section, a
   core with a groove along it). 0, or 2 after a message. */
#define C3_SECTORS 16
static int c3_section(c3_scene *sc, const c3_params *o) {
    double reach[C3_SECTORS], R = 0, hw = 0.5 * (sc->sect[1] - sc->sect[0]), hd = 0.5 * (sc->sect[3] - sc->sect[2]),
           worst = 1;
    int i, k, kw = 0;
    for (k = 0; k < C3_SECTORS; ++k) reach[k] = 0;
    for (i = 0; i < sc->np; ++i) {
        double rho = hypot(sc->x[i] - sc->cx, sc->y[i] - sc->cy) + sc->rad[i];
        if (rho > R) R = rho;
    }
    sc->box_core = 4 * hw * hd < 0.9 * PI * R * R;
    for (i = 0; i < sc->np; ++i) {
        double dx = sc->x[i] - sc->cx, dy = sc->y[i] - sc->cy, r = sc->rad[i], u = (fabs(dx) + r) / hw,
               v = (fabs(dy) + r) / hd, e = sc->box_core ? (u > v ? u : v) : (hypot(dx, dy) + r) / R;
        k = (int)floor((atan2(dy, dx) + PI) / (2 * PI) * C3_SECTORS);
        if (k < 0) k = 0;
        if (k >= C3_SECTORS) k = C3_SECTORS - 1;
        if (e > reach[k]) reach[k] = e;
    }
    for (k = 0; k < C3_SECTORS; ++k)
        if (reach[k] < worst) { worst = reach[k]; kw = k; }
    if (worst >= 0.6) return 0;
    fprintf(stderr, "%s: --geometry %s: not a core: between %.1f and %.1f degrees about the axis (%.6g, %.6g) its "
            "outermost sphere reaches %.2f of the way to the %s, where 0.6 are needed\n", o->name, o->geometry,
            -180 + 360.0 * kw / C3_SECTORS, -180 + 360.0 * (kw + 1) / C3_SECTORS, sc->cx, sc->cy, worst,
            sc->box_core ? "rectangle of its extents" : "circle through its outermost sphere");
    return 2;
}

/* The core's axis from a comment line "# axis X Y" of the file (crush3d's
   --write-geometry writes one): 1 found (X, Y finite), 0 none, -1 malformed. */
static int c3_axis_comment(const char *buf, long len, double *ax, double *ay) {
    long k = 0;
    while (k < len) {
        long e = k, w;
        char line[256];
        while (e < len && buf[e] != '\n') e++;
        w = e - k < (long)sizeof line - 1 ? e - k : (long)sizeof line - 1;
        memcpy(line, buf + k, (size_t)w);
        line[w] = '\0';
        k = e + 1;
        {
            char *p = line, *q;
            while (*p == ' ' || *p == '\t') p++;
            if (*p != '#') continue;
            p++;
            while (*p == ' ' || *p == '\t') p++;
            if (strncmp(p, "axis", 4) != 0 || (p[4] != ' ' && p[4] != '\t')) continue;
            *ax = strtod(p + 4, &q);
            if (q == p + 4) return -1;
            p = q;
            *ay = strtod(p, &q);
            if (q == p || !(*ax - *ax == 0) || !(*ay - *ay == 0)) return -1;
            return 1;
        }
    }
    return 0;
}

/* The core from o->geometry (support/geometry.h: coaldiff's format or GenGeo's
   LSMGeometry, 3D): the spheres in file order, the file's bonds (when it lists
   any) in sc->fbi, fbj, the axis from its "# axis X Y" line or else the
   midpoint of the spheres' extents in x and y. Refused, with one sentence: a
   file that cannot be read or parsed (geometry.h's message: a NaN or
   non-positive radius among them), a 2D file, fewer than 50 spheres, fewer
   than 3 spheres at either end (the platens rest on the lowest and highest
   sphere: a core's ends are flat). 0, or 2 after a message. */
static int c3_load(c3_scene *sc, const c3_params *o) {
    sup_geometry g;
    sup_geometry_error err;
    FILE *f;
    char *buf = NULL;
    long len = -1;
    double t0 = sup_now(), xl = HUGE_VAL, xh = -HUGE_VAL, yl = HUGE_VAL, yh = -HUGE_VAL;
    int st, i, ends[2], axis;
    memset(&g, 0, sizeof g);
    if ((f = fopen(o->geometry, "rb")) != NULL && fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) >= 0 &&
        fseek(f, 0, SEEK_SET) == 0 && (buf = (char *)malloc((size_t)len + 1)) != NULL &&
        fread(buf, 1, (size_t)len, f) != (size_t)len)
        len = -1;
    if (f) fclose(f);
    if (!buf || len < 0) {
        fprintf(stderr, "%s: --geometry %s: cannot read it: %s\n", o->name, o->geometry, strerror(errno ? errno : EIO));
        free(buf);
        return 2;
    }
    sc->file_bytes = len;
    sc->file_crc = sup_crc32(0, buf, (size_t)len);
    st = sup_geometry_load_any(o->geometry, &g, &err);
    if (st != SUP_GEOMETRY_OK) {
        fprintf(stderr, "%s: --geometry %s: %s\n", o->name, o->geometry, err.msg);
        sup_geometry_free(&g); free(buf);
        return 2;
    }
    if (g.dim != 3) {
        fprintf(stderr, "%s: --geometry %s: a 2D geometry (%d disks); %s builds a 3D core: give a 3D file (spheres: "
                "GenGeo's MNTable3D.write, or coaldiff's format with 'dimension 3')\n", o->name, o->geometry, g.np,
                o->name);
        sup_geometry_free(&g); free(buf);
        return 2;
    }
    if (g.np < 50) {
        fprintf(stderr, "%s: --geometry %s: %d spheres; a core needs at least 50\n", o->name, o->geometry, g.np);
        sup_geometry_free(&g); free(buf);
        return 2;
    }
    axis = c3_axis_comment(buf, len, &sc->cx, &sc->cy);
    free(buf);
    if (axis < 0) {
        fprintf(stderr, "%s: --geometry %s: its '# axis' line does not give two finite numbers X Y\n", o->name,
                o->geometry);
        sup_geometry_free(&g);
        return 2;
    }
    sc->np = sc->n_packed = g.np;
    sc->x = g.x; sc->y = g.y; sc->z = g.z; sc->rad = g.radius;
    g.x = g.y = g.z = g.radius = NULL;
    if (g.nb > 0) { sc->nfb = g.nb; sc->fbi = g.bi; sc->fbj = g.bj; g.bi = g.bj = NULL; }
    sc->file_format = g.format;
    sup_geometry_free(&g);
    for (i = 0; i < sc->np; ++i) {
        double r = sc->rad[i];
        if (sc->x[i] - r < xl) xl = sc->x[i] - r;
        if (sc->x[i] + r > xh) xh = sc->x[i] + r;
        if (sc->y[i] - r < yl) yl = sc->y[i] - r;
        if (sc->y[i] + r > yh) yh = sc->y[i] + r;
    }
    sc->axis_from_file = axis == 1;
    if (!sc->axis_from_file) { sc->cx = 0.5 * (xl + xh); sc->cy = 0.5 * (yl + yh); }
    sc->sect[0] = xl; sc->sect[1] = xh; sc->sect[2] = yl; sc->sect[3] = yh;
    if ((st = c3_section(sc, o)) != 0) return st;
    for (i = 0; i < 2; ++i)
        if ((ends[i] = c3_end_count(sc, i)) < 3) {
            fprintf(stderr, "%s: --geometry %s: not a core with flat ends: %d sphere%s within 0.01 r_mean of the %s "
                    "(the %s platen starts there and needs at least 3 to rest on; a core's ends are flat, cut or "
                    "packed against a plane)\n", o->name, o->geometry, ends[i], ends[i] == 1 ? " lies" : "s lie",
                    i ? "highest top" : "lowest bottom", i ? "upper" : "lower");
            return 2;
        }
    sc->pack_seconds = sup_now() - t0;
    return 0;
}

/* The Laguerre cells of the core, clipped by its outline: the cylinder one
   radius outside the outermost centres (radius max (rho_i + r_i) about the
   axis, a polygon of sides o->facet mean radii) between the planes one radius
   below the lowest and above the highest centre (the platens' starting
   planes, on the packer's flat end layers). Every pair with a face of area > 0 becomes a bond; writes the
   bonds (li, lj), their g = D_m A / d, face areas and opening conductances,
   the cell volumes and the outer surface's conductances (ksurf). */
static int c3_cells(c3_scene *sc, const c3_params *o) {
    cs_packing p;
    cs_cells cl;
    double *planes, *plane_c, *gp = NULL, *kb = NULL, *cb = NULL, lo[3], hi[3], R = 0, zl = HUGE_VAL, zh = -HUGE_VAL;
    int i, k, st, fail = 0, nb = 0;
    double t0 = sup_now();
    memset(&p, 0, sizeof p);
    p.dim = 3; p.n = sc->np; p.x = sc->x; p.y = sc->y; p.z = sc->z; p.r = sc->rad;
    cs_packing_box(&p);
    for (i = 0; i < sc->np; ++i) {
        double rho = hypot(sc->x[i] - sc->cx, sc->y[i] - sc->cy) + sc->rad[i];
        if (rho > R) R = rho;
        if (sc->z[i] - sc->rad[i] < zl) zl = sc->z[i] - sc->rad[i];
        if (sc->z[i] + sc->rad[i] > zh) zh = sc->z[i] + sc->rad[i];
    }
    /* the platens start on the lowest and highest sphere: the flat end layers
       (the packer's wall layers) lie within its overlaps (~1e-3 r_mean) of
       them, so the platens seat on tens of spheres at once, unstressed */
    sc->radius = R; sc->z_lo = zl; sc->z_hi = zh; sc->h0 = zh - zl;
    sc->area = PI * R * R;
    lo[0] = sc->cx - R; hi[0] = sc->cx + R; lo[1] = sc->cy - R; hi[1] = sc->cy + R; lo[2] = zl; hi[2] = zh;
    if (sc->box_core) { /* a file's box core: its outline is the box of its extents, no polygon */
        lo[0] = sc->sect[0]; hi[0] = sc->sect[1]; lo[1] = sc->sect[2]; hi[1] = sc->sect[3];
        sc->area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        planes = (double *)malloc(4 * sizeof(double));
        sc->nplanes = 0;
    } else
        planes = c3_outline_planes(sc->cx, sc->cy, R, o->facet * p.r_mean, &sc->nplanes);
    plane_c = planes ? (double *)calloc((size_t)(6 + sc->nplanes), sizeof(double)) : NULL; /* all open to c = 0 */
    if (!planes || !plane_c) {
        fprintf(stderr, "%s: out of memory for the core's outline\n", o->name);
        free(planes); free(plane_c);
        return CD_ERR_WORK_SIZE;
    }
    st = cs_cells_build(&p, lo, hi, sc->nplanes, sc->nplanes ? planes : NULL, &cl);
    if (st == CD_OK) {
        gp = (double *)c3_alloc((size_t)cl.np, sizeof(double), &fail);
        kb = (double *)c3_alloc((size_t)sc->np, sizeof(double), &fail);
        cb = (double *)c3_alloc((size_t)sc->np, sizeof(double), &fail);
        st = fail ? CD_ERR_WORK_SIZE : cd_cells_links(&cl.s, &cl.o, o->dm, gp);
    }
    if (st == CD_OK) st = cd_cells_boundary(&cl.s, &cl.o, o->dm, plane_c, kb, cb, &cl.where);
    for (i = 0; st == CD_OK && i < sc->np; ++i)
        if (!(cl.o.measure[i] > 0)) { st = CD_ERR_INVALID_ARGUMENT; cl.where = i; } /* a swallowed cell */
    for (k = 0; st == CD_OK && k < cl.np; ++k) nb += cl.o.face[k] > 0;
    if (st == CD_OK && sc->nfb > 0) return c3_cells_file_bonds(sc, o, &cl, gp, kb, planes, plane_c, cb, t0);
    if (st == CD_OK) {
        size_t m = (size_t)nb;
        sc->nb = nb;
        sc->li = (int *)c3_alloc(m, sizeof(int), &fail); sc->lj = (int *)c3_alloc(m, sizeof(int), &fail);
        sc->g = (double *)c3_alloc(m, sizeof(double), &fail); sc->face = (double *)c3_alloc(m, sizeof(double), &fail);
        sc->open_i = (double *)c3_alloc(m, sizeof(double), &fail);
        sc->open_j = (double *)c3_alloc(m, sizeof(double), &fail);
        sc->measure = (double *)c3_alloc((size_t)sc->np, sizeof(double), &fail);
        sc->ksurf = (double *)c3_alloc((size_t)sc->np, sizeof(double), &fail);
        if (fail) st = CD_ERR_WORK_SIZE;
    }
    if (st == CD_OK) {
        int b = 0;
        for (i = 0; i < sc->np; ++i) { sc->measure[i] = cl.o.measure[i]; sc->ksurf[i] = kb[i]; sc->k_surface += kb[i]; }
        for (k = 0; st == CD_OK && k < cl.np; ++k) {
            double ki = 0, kj = 0;
            if (!(cl.o.face[k] > 0)) continue;
            st = cd_cells_opening(&cl.s, &cl.o, k, o->dm, &ki, &kj);
            sc->li[b] = cl.pi[k]; sc->lj[b] = cl.pj[k]; sc->g[b] = gp[k]; sc->face[b] = cl.o.face[k];
            sc->open_i[b] = ki; sc->open_j[b] = kj;
            b++;
        }
    }
    if (st) fprintf(stderr, "%s: Laguerre cells: %s (at %ld)\n", o->name, cd_status_message(st), cl.where);
    sc->cells_seconds = sup_now() - t0;
    cs_cells_free(&cl);
    free(planes); free(plane_c); free(gp); free(kb); free(cb);
    return st;
}

/* The mechanics: spheres of density 1 kg/m^3 at rest, unit quaternions, the
   bonds, the two platens on the outline's ends. */
static int c3_mechanics(c3_scene *sc, const c3_params *o) {
    size_t n = (size_t)sc->np, nb = (size_t)sc->nb, cap;
    int fail = 0, i, k, st;
    double rm = 0;
    unsigned long long rng = (unsigned long long)o->seed * 0x2545F4914F6CDD1DULL + 12345;
    sc->cap = 16 * sc->np + 64;
    cap = (size_t)sc->cap;
#define C3_N(p) (p) = (double *)c3_alloc(n, sizeof(double), &fail)
    C3_N(sc->vx); C3_N(sc->vy); C3_N(sc->vz); C3_N(sc->qw); C3_N(sc->qx); C3_N(sc->qy); C3_N(sc->qz);
    C3_N(sc->wx); C3_N(sc->wy); C3_N(sc->wz); C3_N(sc->fx); C3_N(sc->fy); C3_N(sc->fz);
    C3_N(sc->tx); C3_N(sc->ty); C3_N(sc->tz); C3_N(sc->mass); C3_N(sc->inert);
#undef C3_N
    sc->rest = (double *)c3_alloc(nb, sizeof(double), &fail);
    sc->frame = (double *)c3_alloc(nb * DEM_BOND_FRAME3D, sizeof(double), &fail);
    sc->strength = (double *)c3_alloc(nb, sizeof(double), &fail);
    sc->broken = (unsigned char *)c3_alloc(nb, 1, &fail);
    sc->blist = (int *)c3_alloc(nb, sizeof(int), &fail);
    sc->ci = (int *)c3_alloc(cap, sizeof(int), &fail); sc->cj = (int *)c3_alloc(cap, sizeof(int), &fail);
    sc->cb = (int *)c3_alloc(cap, sizeof(int), &fail);
    sc->utx = (double *)c3_alloc(cap, sizeof(double), &fail);
    sc->uty = (double *)c3_alloc(cap, sizeof(double), &fail);
    sc->utz = (double *)c3_alloc(cap, sizeof(double), &fail);
    if (fail) return DEM_ERR_CAPACITY;
    for (i = 0; i < sc->np; ++i) {
        double r = sc->rad[i];
        sc->mass[i] = 4.0 / 3.0 * PI * r * r * r;
        sc->inert[i] = dem_sphere_inertia(sc->mass[i], r);
        sc->qw[i] = 1;
        rm += r / sc->np;
    }
    for (k = 0; k < sc->nb; ++k) sc->strength[k] = 1 + o->spread * (2 * c3_uniform(&rng) - 1);
    sc->s = dem_default_system3d();
    sc->s.p.n = sc->np;
    sc->s.p.x = sc->x; sc->s.p.y = sc->y; sc->s.p.z = sc->z;
    sc->s.p.vx = sc->vx; sc->s.p.vy = sc->vy; sc->s.p.vz = sc->vz;
    sc->s.p.qw = sc->qw; sc->s.p.qx = sc->qx; sc->s.p.qy = sc->qy; sc->s.p.qz = sc->qz;
    sc->s.p.wx = sc->wx; sc->s.p.wy = sc->wy; sc->s.p.wz = sc->wz;
    sc->s.p.fx = sc->fx; sc->s.p.fy = sc->fy; sc->s.p.fz = sc->fz;
    sc->s.p.tx = sc->tx; sc->s.p.ty = sc->ty; sc->s.p.tz = sc->tz;
    sc->s.p.radius = sc->rad; sc->s.p.mass = sc->mass; sc->s.p.inertia = sc->inert;
    sc->s.b.n = sc->nb; sc->s.b.i = sc->li; sc->s.b.j = sc->lj; sc->s.b.rest = sc->rest;
    sc->s.b.frame = sc->frame; sc->s.b.broken = sc->broken; sc->s.b.strength = sc->strength;
    /* wall 0: the lower platen (normal up, moving up); wall 1: the upper one */
    for (k = 0; k < 2; ++k) {
        sc->wpx[k] = sc->cx; sc->wpy[k] = sc->cy; sc->wnx[k] = sc->wny[k] = 0; sc->wvx[k] = sc->wvy[k] = 0;
    }
    sc->wpz[0] = sc->z_lo; sc->wnz[0] = 1; sc->wvz[0] = o->speed;
    sc->wpz[1] = sc->z_hi; sc->wnz[1] = -1; sc->wvz[1] = -o->speed;
    sc->s.w.n = 2;
    sc->s.w.px = sc->wpx; sc->s.w.py = sc->wpy; sc->s.w.pz = sc->wpz;
    sc->s.w.nx = sc->wnx; sc->s.w.ny = sc->wny; sc->s.w.nz = sc->wnz;
    sc->s.w.vx = sc->wvx; sc->s.w.vy = sc->wvy; sc->s.w.vz = sc->wvz;
    sc->s.w.fx = sc->wfx; sc->s.w.fy = sc->wfy; sc->s.w.fz = sc->wfz;
    sc->s.c.cap = sc->cap; sc->s.c.i = sc->ci; sc->s.c.j = sc->cj; sc->s.c.bond = sc->cb;
    sc->s.c.utx = sc->utx; sc->s.c.uty = sc->uty; sc->s.c.utz = sc->utz;
    sc->s.broken_list = sc->blist; sc->s.broken_cap = sc->nb;
    sc->s.prm.bond_kn = o->kn;
    sc->s.prm.bond_ks = 0.2 * o->kn;
    sc->s.prm.bond_kt = 0.2 * o->kn * rm * rm;
    sc->s.prm.bond_kb = 0.2 * o->kn * rm * rm;
    sc->s.prm.bond_lambda = 1;
    sc->s.prm.bond_tensile_strength = o->tensile;
    sc->s.prm.bond_shear_strength = o->shear;
    sc->s.prm.contact_kn = o->kn;
    sc->s.prm.contact_kt = 0.25 * o->kn;
    sc->s.prm.restitution = 0.5;
    sc->s.prm.friction = 0.5;
    sc->s.prm.wall_friction = 0.5;
    sc->s.prm.local_damping = o->damping;
    sc->s.prm.skin = 0.2 * rm;
    sc->s.work_bytes = dem_work_bytes3d(&sc->s);
    sc->s.work = sc->dem_work = c3_alloc(sc->s.work_bytes, 1, &fail);
    if (fail || sc->s.work_bytes == 0) return DEM_ERR_CAPACITY;
    if ((st = dem_bonds_init3d(&sc->s)) != DEM_OK) return st;
    return dem_check3d(&sc->s, NULL);
}

/* The diffusion: c = 1 everywhere, the cells' volumes and conductances, the
   outer surface exposed (cd_expose_surface); a bond that breaks later opens
   its face on both sides (open_i, open_j). */
static int c3_diffusion(c3_scene *sc, const c3_params *o) {
    size_t n = (size_t)sc->np;
    int fail = 0, i, k, st;
    long where = -1;
    sc->c = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->kenv = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->cenv = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->role = (unsigned char *)c3_alloc(n, 1, &fail);
    sc->nbonds = (int *)c3_alloc(n, sizeof(int), &fail);
    sc->c_ref = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->kenv_ref = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->role_ref = (unsigned char *)c3_alloc(n, 1, &fail);
    sc->g_ref = (double *)c3_alloc((size_t)sc->nb, sizeof(double), &fail);
    if (fail) return CD_ERR_WORK_SIZE;
    for (i = 0; i < sc->np; ++i) sc->c[i] = sc->c_ref[i] = 1;
    for (k = 0; k < sc->nb; ++k) sc->g_ref[k] = sc->g[k];
    for (k = 0; k < sc->nb; ++k) { sc->nbonds[sc->li[k]]++; sc->nbonds[sc->lj[k]]++; }
    sc->d = cd_default_system();
    sc->d.p.n = sc->np; sc->d.p.c = sc->c; sc->d.p.measure = sc->measure;
    sc->d.p.role = sc->role; sc->d.p.k_env = sc->kenv; sc->d.p.c_env = sc->cenv;
    sc->d.l.n = sc->nb; sc->d.l.i = sc->li; sc->d.l.j = sc->lj; sc->d.l.g = sc->g;
    sc->d.work_bytes = cd_work_bytes(&sc->d, CD_EULER);
    sc->d.work = sc->cd_work = c3_alloc(sc->d.work_bytes, 1, &fail);
    if (fail) return CD_ERR_WORK_SIZE;
    sc->exp = cd_default_exposure();
    sc->exp.k_surface = sc->ksurf; sc->exp.open_i = sc->open_i; sc->exp.open_j = sc->open_j;
    sc->exp.k_env = sc->kenv; sc->exp.role = sc->role; sc->exp.g = sc->g;
    sc->dref = sc->d; /* the same work block: the two systems step one after the other */
    sc->dref.p.c = sc->c_ref; sc->dref.p.role = sc->role_ref; sc->dref.p.k_env = sc->kenv_ref;
    sc->dref.l.g = sc->g_ref;
    if ((st = cd_expose_surface(&sc->d, &sc->exp)) == CD_OK && (st = cd_check(&sc->d, &where)) == CD_OK)
        st = cd_prepare(&sc->d);
    if (st == CD_OK) {
        cd_exposure e = sc->exp;
        e.open_i = e.open_j = NULL; e.k_env = sc->kenv_ref; e.role = sc->role_ref; e.g = sc->g_ref;
        if ((st = cd_expose_surface(&sc->dref, &e)) == CD_OK && (st = cd_check(&sc->dref, &where)) == CD_OK)
            st = cd_prepare(&sc->dref);
    }
    if (st) { fprintf(stderr, "%s: diffusion: %s (at %ld)\n", o->name, cd_status_message(st), where); return st; }
    {
        cd_stats cs;
        sc->held0 = cd_get_stats(&sc->d, &cs) == CD_OK ? cs.held : NAN;
    }
    return CD_OK;
}

static void c3_free(c3_scene *sc) {
    /* cells_scene.h's sheet-test functions this program does not call */
    (void)cs_sheet_run; (void)cs_contacts; (void)cs_packing_load;
    void *v[] = {sc->x, sc->y, sc->z, sc->vx, sc->vy, sc->vz, sc->qw, sc->qx, sc->qy, sc->qz, sc->wx, sc->wy,
                 sc->wz, sc->fx, sc->fy, sc->fz, sc->tx, sc->ty, sc->tz, sc->rad, sc->mass, sc->inert,
                 sc->rest, sc->frame, sc->strength, sc->utx, sc->uty, sc->utz, sc->broken, sc->li, sc->lj,
                 sc->ci, sc->cj, sc->cb, sc->blist, sc->dem_work, sc->c, sc->measure, sc->kenv, sc->cenv,
                 sc->ksurf, sc->g, sc->face, sc->open_i, sc->open_j, sc->role, sc->nbonds, sc->cd_work,
                 sc->c_ref, sc->kenv_ref, sc->g_ref, sc->role_ref, sc->fbi, sc->fbj};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
    memset(sc, 0, sizeof *sc);
}

/* The whole scene: packed, or from o->geometry (c3_load). 0, or 1 or 2 (a
   refused file) after a message. */
static int c3_build(c3_scene *sc, const c3_params *o) {
    int st;
    memset(sc, 0, sizeof *sc);
    if (o->geometry && *o->geometry) {
        if ((st = c3_load(sc, o)) != 0) return st;
    } else if ((st = c3_pack(sc, o)) != DEM_OK) {
        fprintf(stderr, "%s: packing: %s\n", o->name, dem_status_message(st));
        return 1;
    }
    if (c3_cells(sc, o) != CD_OK) return o->geometry && *o->geometry ? 2 : 1; /* a file's cells: refused */
    if ((st = c3_mechanics(sc, o)) != DEM_OK) {
        fprintf(stderr, "%s: mechanics: %s\n", o->name, dem_status_message(st));
        return 1;
    }
    return c3_diffusion(sc, o) != CD_OK;
}

/* For the bonds dem.h broke in the last step (its broken_list): their links
   opened in the diffusion (g = 0, D_m A / h on each side to the outside,
   both ends exposed), the intact bonds counted. How many opened, or -1. */
static int c3_break_bonds(c3_scene *sc, const c3_params *o) {
    int e, st, opened = 0, n = sc->s.n_broken < sc->s.broken_cap ? sc->s.n_broken : sc->s.broken_cap;
    for (e = 0; e < n; ++e) {
        int k = sc->blist[e];
        if (sc->g[k] != 0) { sc->nbonds[sc->li[k]]--; sc->nbonds[sc->lj[k]]--; }
    }
    if ((st = cd_open_links(&sc->d, &sc->exp, sc->blist, n, &opened)) != CD_OK) {
        fprintf(stderr, "%s: opening broken bonds: %s\n", o->name, cd_status_message(st));
        return -1;
    }
    return opened;
}

/* The affine (Voigt) estimate of the core's axial modulus C33 under a
   uniaxial strain along z, from the bonds at rest: (1/V) sum over bonds of
   [kn d^2 n_z^4 + ks ((r_i + r_j)/d)^2 d^2 n_z^2 (1 - n_z^2)] (dem.h's shear
   spring acts at the contact point, hence (r_i + r_j)/d), V the outline's
   volume pi R^2 h0; *rho the spheres' mass over V. An upper bound on the
   stiffness (the random network relaxes non-affinely); measured within 10%
   of the interior gauge modulus on this core. */
static double c3_affine_modulus(const c3_scene *sc, double *rho) {
    double sum = 0, mass = 0, V = sc->area * sc->h0;
    double kn = sc->s.prm.bond_kn, ks = sc->s.prm.bond_ks;
    int k, i;
    for (k = 0; k < sc->nb; ++k) {
        int a = sc->li[k], b = sc->lj[k];
        double dx = sc->x[b] - sc->x[a], dy = sc->y[b] - sc->y[a], dz = sc->z[b] - sc->z[a];
        double d2 = dx * dx + dy * dy + dz * dz, nz2, rr;
        if (!(d2 > 0)) continue;
        nz2 = dz * dz / d2; rr = sc->rad[a] + sc->rad[b];
        sum += kn * d2 * nz2 * nz2 + ks * rr * rr * nz2 * (1 - nz2);
    }
    for (i = 0; i < sc->np; ++i) mass += sc->mass[i];
    if (rho) *rho = mass / V;
    return sum / V;
}

/* The mean compressive force of the two platens (N) and their gap (m). */
static double c3_platen_force(const c3_scene *sc) { return 0.5 * (sc->wfz[1] - sc->wfz[0]); }
static double c3_platen_gap(const c3_scene *sc) { return sc->wpz[1] - sc->wpz[0]; }

#endif /* CRUSH3D_SCENE_H */
