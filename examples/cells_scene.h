/* cells_scene.h - a packing, its Laguerre cells (coaldiff.h) and the plane-sheet test on
   it, shared by examples/calibrate.c and examples/laguerre.c so that both run the same
   test. The includer includes coaldiff.h and support/geometry.h first.

   THE SAMPLE. Disks (2D) or spheres (3D) with centres and radii; its box is the bounding
   box of the particles (min and max of x -+ r along each axis): the walls of the packer
   that made it (dem_random_pack, dem_random_pack3d and GenGeo's InsertGenerator all leave
   the outer particles touching their walls). The cells tile that box.

   THE SHEET TEST ALONG AN AXIS (cs_sheet_run). The two faces of the box across the axis
   are held, the others sealed, through the cells' boundary faces (cd_cells_boundary): a
   boundary cell exchanges D_m A_b / h_b with the held value on the plane, so the thickness
   l is the box's and nothing is left to choose.
     half time    every particle starts at C0 = 1, both faces held at 0; M_t / M_inf =
                  released / sum m_i; the half time t_1/2 where it crosses 1/2 (inverse
                  quadratic interpolation through the three steps around it), and
                  D_m = tau_1/2 l^2 / t_1/2 with tau_1/2 = cd_sheet_half_tau() (Crank eq. 6).
                  Also the largest |M_t/M_inf - eq. 6 at D_target| up to there.
     steady flux  the low face held at 1, the high one at 0; the steady state by three
                  backward Euler steps of 1e12 l^2 / D (each shrinks the distance to it by
                  that factor times lambda_1), CG to a relative residual of 1e-16 (then
                  the flux is D_m to ~1e-15; at 1e-14 it is ~1e-13: the flux error
                  follows the residual); the fluxes F_lo, F_hi through the two held
                  planes (the boundary faces' D_m A_b / h_b times the drop), and
                  D_m = (F_lo + F_hi)/2 l / (dC A_section).
   Integrator of the half time: RKL2 (cd_advance) in 200 equal steps of the expected half
   time. The half time is set by the slow modes (lambda_1 t_1/2 = pi^2 tau_1/2 = 0.485);
   RKL2 is second order for them; the fast modes only need to be stable (once decayed,
   their share of M_t is exact whatever their timing). Measured (laguerre
   --check-integrator, dem2d_r2_t20 along x): 2000 RKL2 steps move D_m by 1.5e-6, Euler
   in 20000 steps (first order) lies 1.4e-5 above; Euler at the stability limit is off by
   7e-4.
   The two conductance rules:
     laguerre  g_ij = D_m A_ij / d_ij on every face (cd_cells_links), m_i the cell measure;
               an empty cell (a particle swallowed by overlapping neighbours) is left out
               (fixed, no links).
     uniform   the paper's rule: one D_p on every contact (the file's bonds when it lists
               any, else every pair with gap d - r_i - r_j below touch (r_i + r_j)), 2D:
               D_p = D_m / sqrt(3), m = (sqrt(3)/2) d^2, the hexagonal cell; 3D (FCC):
               D_p = D_m d / (2 sqrt 2), m = d^3 / sqrt(2), the rhombic dodecahedron;
               d = the mean diameter. The held faces are the cells' boundary faces in
               both rules, so the two differ in their links and measures only. */
#ifndef CELLS_SCENE_H
#define CELLS_SCENE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "support/work.h"

enum { CS_LAGUERRE = 0, CS_UNIFORM = 1 };

#define CS_SQRT2 1.4142135623730951
#define CS_SQRT3 1.7320508075688772

static void *cs_alloc(size_t count, size_t size) {
    return calloc(count ? count : 1, size);
}

/* ---- the packing ------------------------------------------------------------------ */

typedef struct cs_packing {
    int dim, n;
    double *x, *y, *z, *r;   /* z: 0 in 2D */
    int nb;                  /* bonds listed by the file (0: none) */
    int *bi, *bj;
    double lo[3], hi[3];     /* the box: the particles' bounding box */
    double r_mean, r_min, r_max;
} cs_packing;

static void cs_packing_free(cs_packing *p) {
    free(p->x); free(p->y); free(p->z); free(p->r); free(p->bi); free(p->bj);
    memset(p, 0, sizeof *p);
}

static int cs_packing_alloc(cs_packing *p, int dim, int n, int nb) {
    memset(p, 0, sizeof *p);
    p->dim = dim; p->n = n; p->nb = nb;
    p->x = (double *)cs_alloc((size_t)n, sizeof(double));
    p->y = (double *)cs_alloc((size_t)n, sizeof(double));
    p->z = (double *)cs_alloc((size_t)n, sizeof(double));
    p->r = (double *)cs_alloc((size_t)n, sizeof(double));
    p->bi = (int *)cs_alloc((size_t)nb, sizeof(int));
    p->bj = (int *)cs_alloc((size_t)nb, sizeof(int));
    if (!p->x || !p->y || !p->z || !p->r || !p->bi || !p->bj) { cs_packing_free(p); return -1; }
    return 0;
}

/* The box (bounding box of the particles) and the radius statistics. */
static void cs_packing_box(cs_packing *p) {
    int i, c;
    double sum = 0;
    for (c = 0; c < 3; ++c) { p->lo[c] = HUGE_VAL; p->hi[c] = -HUGE_VAL; }
    p->r_min = HUGE_VAL; p->r_max = 0;
    for (i = 0; i < p->n; ++i) {
        double q[3] = {p->x[i], p->y[i], p->z[i]};
        for (c = 0; c < p->dim; ++c) {
            if (q[c] - p->r[i] < p->lo[c]) p->lo[c] = q[c] - p->r[i];
            if (q[c] + p->r[i] > p->hi[c]) p->hi[c] = q[c] + p->r[i];
        }
        sum += p->r[i];
        if (p->r[i] < p->r_min) p->r_min = p->r[i];
        if (p->r[i] > p->r_max) p->r_max = p->r[i];
    }
    if (p->dim == 2) { p->lo[2] = 0; p->hi[2] = 1; }
    p->r_mean = p->n ? sum / p->n : 0;
}

/* Reads a packing (coaldiff text format or GenGeo .geo, 2D or 3D). 0, or -1 with the
   reader's message in msg. */
static int cs_packing_load(const char *path, cs_packing *p, char *msg, size_t cap) {
    sup_geometry g;
    sup_geometry_error e;
    int i;
    if (sup_geometry_load_any(path, &g, &e) != SUP_GEOMETRY_OK) {
        snprintf(msg, cap, "%s: %s", path, e.msg);
        return -1;
    }
    if (g.np < 2 || cs_packing_alloc(p, g.dim, g.np, g.nb) != 0) {
        snprintf(msg, cap, "%s: %s", path, g.np < 2 ? "fewer than 2 particles" : "out of memory");
        sup_geometry_free(&g);
        return -1;
    }
    for (i = 0; i < g.np; ++i) {
        p->x[i] = g.x[i]; p->y[i] = g.y[i]; p->z[i] = g.z[i]; p->r[i] = g.radius[i];
    }
    for (i = 0; i < g.nb; ++i) { p->bi[i] = g.bi[i]; p->bj[i] = g.bj[i]; }
    sup_geometry_free(&g);
    cs_packing_box(p);
    return 0;
}

/* ---- the cells ------------------------------------------------------------------- */

typedef struct cs_cells {
    int np;                  /* candidate pairs */
    int *pi, *pj;
    cd_cells_spec s;
    cd_cells_out o;          /* measure, face, h_i, boundary faces */
    double seconds;          /* pairs and cells */
    int status;
    long where;
} cs_cells;

static void cs_cells_free(cs_cells *c) {
    free(c->pi); free(c->pj);
    free(c->o.measure); free(c->o.face); free(c->o.h_i);
    free(c->o.bf_particle); free(c->o.bf_plane); free(c->o.bf_face); free(c->o.bf_h);
    memset(c, 0, sizeof *c);
}

/* Candidate pairs closer than rc (cd_cells_pairs, counted first). */
static int cs_pairs(const cs_packing *p, double rc, cs_cells *c) {
    size_t pb = cd_cells_pairs_work_bytes(p->n);
    void *pw = cs_alloc(pb, 1);
    int np = 0, st;
    free(c->pi); free(c->pj);
    c->pi = c->pj = NULL;
    if (!pw) return CD_ERR_WORK_SIZE;
    st = cd_cells_pairs(p->dim, p->n, p->x, p->y, p->z, rc, 0, NULL, NULL, &np, pw, pb);
    if (st == CD_OK || st == CD_ERR_OUTPUT_CAPACITY) {
        c->pi = (int *)cs_alloc((size_t)np, sizeof(int));
        c->pj = (int *)cs_alloc((size_t)np, sizeof(int));
        st = c->pi && c->pj ? cd_cells_pairs(p->dim, p->n, p->x, p->y, p->z, rc, np, c->pi, c->pj, &c->np, pw, pb)
                            : CD_ERR_WORK_SIZE;
    }
    free(pw);
    return st;
}

/* The boundary-face arrays for cap faces. */
static int cs_cells_bf(cs_cells *c, int cap) {
    free(c->o.bf_particle); free(c->o.bf_plane); free(c->o.bf_face); free(c->o.bf_h);
    c->o.bf_cap = cap;
    c->o.bf_particle = (int *)cs_alloc((size_t)cap, sizeof(int));
    c->o.bf_plane = (int *)cs_alloc((size_t)cap, sizeof(int));
    c->o.bf_face = (cd_real *)cs_alloc((size_t)cap, sizeof(cd_real));
    c->o.bf_h = (cd_real *)cs_alloc((size_t)cap, sizeof(cd_real));
    return c->o.bf_particle && c->o.bf_plane && c->o.bf_face && c->o.bf_h ? 0 : -1;
}

/* One try of cd_cells_compute with the present pairs. */
static int cs_cells_try(cs_cells *c) {
    size_t wb = cd_cells_work_bytes(&c->s, &c->o);
    void *w = wb ? cs_alloc(wb, 1) : NULL;
    int st = w ? cd_cells_compute(&c->s, &c->o, w, wb, &c->where) : CD_ERR_WORK_SIZE;
    free(w);
    return st;
}

/* The Laguerre cells of p in the box lo..hi (NULL: the packing's), cut by nplanes
   half-spaces (planes: nplanes x (dim + 1)). The candidate radius starts at 2.5 times the
   largest diameter and grows by 30% while a cell cannot be proven complete. */
static int cs_cells_build(const cs_packing *p, const double *lo, const double *hi, int nplanes,
                          const double *planes, cs_cells *c) {
    double rc = 5 * p->r_max, t0 = sup_now();
    int k, st;
    memset(c, 0, sizeof *c);
    c->o = cd_default_cells_out();
    c->o.measure = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    if (!c->o.measure || cs_cells_bf(c, (2 * p->dim + (nplanes ? 4 : 0)) * p->n) != 0) return CD_ERR_WORK_SIZE;
    for (;;) {
        if ((st = cs_pairs(p, rc, c)) != CD_OK) return st;
        free(c->o.face); free(c->o.h_i);
        c->o.face = (cd_real *)cs_alloc((size_t)c->np, sizeof(cd_real));
        c->o.h_i = (cd_real *)cs_alloc((size_t)c->np, sizeof(cd_real));
        if (!c->o.face || !c->o.h_i) return CD_ERR_WORK_SIZE;
        c->s = cd_default_cells_spec();
        c->s.dim = p->dim; c->s.n = p->n;
        c->s.x = p->x; c->s.y = p->y; c->s.z = p->dim == 3 ? p->z : NULL; c->s.r = p->r;
        c->s.npairs = c->np; c->s.pi = c->pi; c->s.pj = c->pj; c->s.rc = rc;
        for (k = 0; k < 3; ++k) { c->s.lo[k] = lo ? lo[k] : p->lo[k]; c->s.hi[k] = hi ? hi[k] : p->hi[k]; }
        c->s.nplanes = nplanes; c->s.planes = planes;
        st = cs_cells_try(c);
        if (st == CD_ERR_OUTPUT_CAPACITY && c->o.n_bfaces > c->o.bf_cap) {
            if (cs_cells_bf(c, c->o.n_bfaces) != 0) return CD_ERR_WORK_SIZE;
            st = cs_cells_try(c);
        }
        if (st != CD_ERR_CELL_INCOMPLETE) break;
        rc *= 1.3;
    }
    c->status = st;
    c->seconds = sup_now() - t0;
    return st;
}

/* ---- the conductance rules ---------------------------------------------------------- */

static double cs_uniform_g(const cs_packing *p, double D) {
    double d = 2 * p->r_mean;
    return p->dim == 2 ? D / CS_SQRT3 : D * d / (2 * CS_SQRT2);
}

static double cs_uniform_measure(const cs_packing *p) {
    double d = 2 * p->r_mean;
    return p->dim == 2 ? CS_SQRT3 / 2 * d * d : d * d * d / CS_SQRT2;
}

/* The contacts of the uniform rule: the file's bonds if it lists any, else the candidate
   pairs whose gap is below touch (r_i + r_j). *ci, *cj allocated here. */
static int cs_contacts(const cs_packing *p, const cs_cells *c, double touch, int **ci, int **cj, int *nc) {
    int k, m = 0, nmax = p->nb > 0 ? p->nb : c->np;
    *ci = (int *)cs_alloc((size_t)nmax, sizeof(int));
    *cj = (int *)cs_alloc((size_t)nmax, sizeof(int));
    if (!*ci || !*cj) return -1;
    if (p->nb > 0) {
        memcpy(*ci, p->bi, sizeof(int) * (size_t)p->nb);
        memcpy(*cj, p->bj, sizeof(int) * (size_t)p->nb);
        *nc = p->nb;
        return 0;
    }
    for (k = 0; k < c->np; ++k) {
        int a = c->pi[k], b = c->pj[k];
        double dx = p->x[b] - p->x[a], dy = p->y[b] - p->y[a], dz = p->z[b] - p->z[a];
        double d = sqrt(dx * dx + dy * dy + dz * dz), s = p->r[a] + p->r[b];
        if (d - s < touch * s) { (*ci)[m] = a; (*cj)[m++] = b; }
    }
    *nc = m;
    return 0;
}

/* ---- the diffusion network of one rule --------------------------------------------- */

typedef struct cs_net {
    int n, nl;
    int *li, *lj;
    cd_real *g, *m, *k, *ce, *c;
    unsigned char *role;
    cd_system s;
    int n_empty, n_exposed;
} cs_net;

static void cs_net_free(cs_net *q) {
    free(q->li); free(q->lj); free(q->g); free(q->m); free(q->k); free(q->ce); free(q->c); free(q->role);
    free(q->s.work);
    memset(q, 0, sizeof *q);
}

/* Links and measures of the rule (contacts ci, cj for the uniform one). */
static int cs_net_build(const cs_packing *p, const cs_cells *c, int rule, double D, int ncon, const int *ci,
                        const int *cj, cs_net *q) {
    int i, k, cap = rule == CS_LAGUERRE ? c->np : ncon;
    cd_real *gl = NULL;
    memset(q, 0, sizeof *q);
    q->n = p->n;
    q->li = (int *)cs_alloc((size_t)cap, sizeof(int));
    q->lj = (int *)cs_alloc((size_t)cap, sizeof(int));
    q->g = (cd_real *)cs_alloc((size_t)cap, sizeof(cd_real));
    q->m = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    q->k = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    q->ce = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    q->c = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    q->role = (unsigned char *)cs_alloc((size_t)p->n, 1);
    if (!q->li || !q->lj || !q->g || !q->m || !q->k || !q->ce || !q->c || !q->role) return CD_ERR_WORK_SIZE;
    if (rule == CS_LAGUERRE) {
        int st;
        if (!(gl = (cd_real *)cs_alloc((size_t)c->np, sizeof(cd_real)))) return CD_ERR_WORK_SIZE;
        if ((st = cd_cells_links(&c->s, &c->o, D, gl)) != CD_OK) { free(gl); return st; }
        for (k = 0; k < c->np; ++k)
            if (gl[k] > 0) { q->li[q->nl] = c->pi[k]; q->lj[q->nl] = c->pj[k]; q->g[q->nl++] = gl[k]; }
        free(gl);
        for (i = 0; i < p->n; ++i) {
            q->m[i] = c->o.measure[i] > 0 ? c->o.measure[i] : 1;
            if (!(c->o.measure[i] > 0)) { q->role[i] = CD_FIXED; q->n_empty++; }
        }
    } else {
        double gu = cs_uniform_g(p, D), mu = cs_uniform_measure(p);
        for (k = 0; k < ncon; ++k) { q->li[k] = ci[k]; q->lj[k] = cj[k]; q->g[k] = (cd_real)gu; }
        q->nl = ncon;
        for (i = 0; i < p->n; ++i) q->m[i] = (cd_real)mu;
    }
    q->s = cd_default_system();
    q->s.p.n = p->n; q->s.p.c = q->c; q->s.p.measure = q->m; q->s.p.role = q->role;
    q->s.p.k_env = q->k; q->s.p.c_env = q->ce;
    q->s.l.n = q->nl; q->s.l.i = q->li; q->s.l.j = q->lj; q->s.l.g = q->g;
    return CD_OK;
}

/* Holds the planes of the axis at c_lo and c_hi (the rest sealed) through the boundary
   faces, sets the roles, the start value c0 and cd_prepare. */
static int cs_net_hold(cs_net *q, const cs_cells *c, int axis, double D, double c_lo, double c_hi, double c0) {
    double plane_c[6 + 0];
    int i, st;
    long where;
    size_t wb;
    for (i = 0; i < 6; ++i) plane_c[i] = NAN;
    plane_c[2 * axis] = c_lo;
    plane_c[2 * axis + 1] = c_hi;
    if (c->s.nplanes > 0) return CD_ERR_INVALID_ARGUMENT; /* the sheet is a box */
    if ((st = cd_cells_boundary(&c->s, &c->o, D, plane_c, q->k, q->ce, &where)) != CD_OK) return st;
    q->n_exposed = 0;
    for (i = 0; i < q->n; ++i) {
        if (q->role[i] == CD_FIXED) { q->k[i] = 0; continue; }
        q->role[i] = q->k[i] > 0 ? CD_EXPOSED : CD_FREE;
        q->n_exposed += q->k[i] > 0;
        q->c[i] = (cd_real)c0;
    }
    q->s.released = 0;
    wb = cd_work_bytes(&q->s, CD_RKL2);
    if (cd_work_bytes(&q->s, CD_BACKWARD_EULER) > wb) wb = cd_work_bytes(&q->s, CD_BACKWARD_EULER);
    q->s.max_substeps = 100000000; /* Euler sub-cycles a 200th of the half time */
    if (!q->s.work) {
        if (!(q->s.work = cs_alloc(wb, 1))) return CD_ERR_WORK_SIZE;
        q->s.work_bytes = wb;
    }
    if ((st = cd_check(&q->s, &where)) != CD_OK) return st;
    return cd_prepare(&q->s);
}

/* ---- the sheet test ----------------------------------------------------------------- */

typedef struct cs_sheet {
    double l, section;        /* thickness along the axis, the cross-section's width / area */
    double t_half, D_half;    /* half time, D_m from it */
    double max_dev;           /* largest |M_t/M_inf - Crank eq. 6 at D_target| before t_1/2 */
    double D_flux, flux_lo, flux_hi;
    long rate_evals;          /* RKL2 stages or Euler steps of the half-time run */
    int cg_iterations;        /* of the last steady-state step */
    double cg_tol;            /* the CG tolerance it reached (1e-16, or 1e-14 .. 1e-12 after stagnation) */
    int n_links, n_empty, n_exposed;
    double seconds_half, seconds_flux;
    int status;
} cs_sheet;

/* t where the quadratic through (M_a, t_a), (M_b, t_b), (M_c, t_c) takes M = 1/2 (t as
   a function of M: M is monotone). */
static double cs_inverse_quadratic(const double t[3], const double M[3]) {
    double h = 0.5, s = 0;
    int a, b;
    for (a = 0; a < 3; ++a) {
        double w = t[a];
        for (b = 0; b < 3; ++b)
            if (b != a) w *= (h - M[b]) / (M[a] - M[b]);
        s += w;
    }
    return s;
}

/* The half time along axis: steps of 1/nsteps of the expected t_1/2 (RKL2, or Euler
   sub-cycled at the stability limit) until M_t/M_inf passes 1/2. */
static int cs_half_time(cs_net *q, const cs_cells *c, int axis, double D, cd_method method, int nsteps,
                        cs_sheet *out) {
    double tau_h = cd_sheet_half_tau(), dt, t = 0, M_inf = 0, tk[3] = {0, 0, 0}, Mk[3] = {0, 0, 0};
    double t0 = sup_now();
    int i, st, k;
    if ((st = cs_net_hold(q, c, axis, D, 0.0, 0.0, 1.0)) != CD_OK) return st;
    for (i = 0; i < q->n; ++i)
        if (q->role[i] != CD_FIXED) M_inf += (double)q->m[i];
    dt = tau_h * out->l * out->l / D / nsteps;
    out->max_dev = 0;
    out->rate_evals = 0;
    for (k = 0; k < 100 * nsteps; ++k) {
        double M;
        if ((st = cd_advance(&q->s, method, dt)) != CD_OK) return st;
        out->rate_evals += q->s.last_iterations;
        t += dt;
        M = q->s.released / M_inf;
        tk[0] = tk[1]; tk[1] = tk[2]; tk[2] = t;
        Mk[0] = Mk[1]; Mk[1] = Mk[2]; Mk[2] = M;
        if (fabs(M - cd_sheet_loss(D * t / (out->l * out->l), 1e-12)) > out->max_dev && M <= 0.5)
            out->max_dev = fabs(M - cd_sheet_loss(D * t / (out->l * out->l), 1e-12));
        if (M >= 0.5 && k >= 2) break;
    }
    if (k == 100 * nsteps) return CD_ERR_TOO_MUCH_WORK;
    out->t_half = cs_inverse_quadratic(tk, Mk);
    out->D_half = tau_h * out->l * out->l / out->t_half;
    out->seconds_half = sup_now() - t0;
    return CD_OK;
}

/* The steady flux along axis: low face at 1, high face at 0. */
static int cs_steady_flux(cs_net *q, const cs_cells *c, int axis, double D, cs_sheet *out) {
    double t0 = sup_now(), dt;
    int k, st;
    if ((st = cs_net_hold(q, c, axis, D, 1.0, 0.0, 0.0)) != CD_OK) return st;
    q->s.cg_tol = 1e-16; /* round-off; a CG that stagnates above it tries 100 times looser */
    q->s.cg_max_iter = 5000 + q->n / 2;
    dt = 1e12 * out->l * out->l / D;
    for (k = 0; k < 3; ++k) {
        while ((st = cd_step(&q->s, CD_BACKWARD_EULER, dt)) == CD_ERR_NO_CONVERGENCE && q->s.cg_tol < 1e-11)
            q->s.cg_tol *= 100;
        if (st != CD_OK) return st;
    }
    out->cg_iterations = q->s.last_iterations;
    out->cg_tol = q->s.cg_tol;
    out->flux_lo = out->flux_hi = 0;
    for (k = 0; k < c->o.n_bfaces; ++k) {
        int i = c->o.bf_particle[k], pl = c->o.bf_plane[k];
        double kb = c->o.bf_face[k] > 0 ? D * (double)c->o.bf_face[k] / (double)c->o.bf_h[k] : 0;
        if (q->role[i] == CD_FIXED) continue;
        if (pl == 2 * axis) out->flux_lo += kb * (1 - (double)q->c[i]);
        if (pl == 2 * axis + 1) out->flux_hi += kb * (double)q->c[i];
    }
    out->D_flux = 0.5 * (out->flux_lo + out->flux_hi) * out->l / out->section;
    out->seconds_flux = sup_now() - t0;
    return CD_OK;
}

/* The sheet test of one rule along one axis: the half time (CD_RKL2 or CD_EULER, nsteps
   steps to the expected half time; 0: 200) and the steady flux. */
static int cs_sheet_run(const cs_packing *p, const cs_cells *c, int axis, int rule, double D, int ncon,
                        const int *ci, const int *cj, cd_method method, int nsteps, cs_sheet *out) {
    cs_net q;
    int k, st;
    memset(out, 0, sizeof *out);
    out->l = p->hi[axis] - p->lo[axis];
    out->section = 1;
    for (k = 0; k < p->dim; ++k)
        if (k != axis) out->section *= p->hi[k] - p->lo[k];
    st = cs_net_build(p, c, rule, D, ncon, ci, cj, &q);
    if (st == CD_OK) st = cs_half_time(&q, c, axis, D, method, nsteps > 0 ? nsteps : 200, out);
    if (st == CD_OK) st = cs_steady_flux(&q, c, axis, D, out);
    out->n_links = q.nl;
    out->n_empty = q.n_empty;
    out->n_exposed = q.n_exposed;
    out->status = st;
    cs_net_free(&q);
    return st;
}

/* The work of cs_sheet_run before it runs, in particle-passes (work.h): the half time's
   nsteps (+ 3) steps of cd_advance at the network's dt_max (RKL2 stages or Euler
   sub-steps), and the steady state's three backward Euler steps at their CG bound, capped
   by cg_max_iter. 0 with *passes set, or a status. */
static inline int cs_sheet_work(const cs_packing *p, const cs_cells *c, int axis, int rule, double D, int ncon,
                         const int *ci, const int *cj, cd_method method, int nsteps, double *passes) {
    cs_net q;
    double l = p->hi[axis] - p->lo[axis], dt, per_step, cg;
    int st = cs_net_build(p, c, rule, D, ncon, ci, cj, &q);
    *passes = HUGE_VAL;
    if (nsteps <= 0) nsteps = 200;
    if (st == CD_OK) st = cs_net_hold(&q, c, axis, D, 0.0, 0.0, 1.0);
    if (st == CD_OK) {
        dt = cd_sheet_half_tau() * l * l / D / nsteps;
        per_step = sup_step_passes(method, dt, q.s.dt_max, 1e-16);
        cg = sup_step_passes(CD_BACKWARD_EULER, 1e12 * l * l / D, q.s.dt_max, 1e-16);
        if (cg > 5.0 + 5000 + q.n / 2) cg = 5.0 + 5000 + q.n / 2;
        *passes = ((nsteps + 3) * per_step + 3 * cg) * q.n;
    }
    cs_net_free(&q);
    return st;
}

#endif /* CELLS_SCENE_H */
