/* tradeoff_scene.h - the two scenes of examples/tradeoff, compiled once per
   precision.

   coaldiff.h has an include guard and one CD_REAL per translation unit, so the
   double and float runs live in two translation units (tradeoff.c and
   tradeoff_float.c) that both include this file after coaldiff.h:

     part 1 (always): the run description and result shared by both units,
            the prototypes of the two runners, and the estimate of a run's
            work before it starts (tr_estimate_of);
     part 2 (only when TR_RUN_NAME is defined): the scene body, which defines
            the one extern function TR_RUN_NAME (tradeoff_run_double or
            tradeoff_run_float) with everything else static.

   The geometry (dem.h) is built in double in both; the concentrations,
   measures, conductances and time steps are cd_real; the budgets (released,
   rounding) are double in both (coaldiff.h accumulates them in double).
*/

/* ---- part 1: the interface ------------------------------------------------- */
#ifndef TRADEOFF_SCENE_API
#define TRADEOFF_SCENE_API

#include <limits.h>
#include "support/work.h"

enum { TR_SHEET = 0, TR_CYLINDER = 1 };

typedef struct tr_spec {
    int scene;          /* TR_SHEET or TR_CYLINDER */
    int method;         /* a cd_method */
    int resolution;     /* sheet: rows; cylinder: radius R in particle radii */
    int cols;           /* sheet: particles per row (periodic sides) */
    double dp;          /* D_p */
    double dt_mult;     /* dt = dt_mult x dt_max (the explicit limit) */
    double tau_end;     /* cylinder: run to D_m t / a_cells^2 = tau_end */
    double min_seconds; /* runs shorter than this are repeated ... */
    int repeats;        /* ... this many times in all, and the median kept */
} tr_spec;

#define TR_ERR_SETUP (-100)  /* the scene or its curve could not be set up (memory, sizes) */
#define TR_ERR_STEPS (-101)  /* a run took more steps than its curve holds */

typedef struct tr_result {
    int status;         /* CD_OK, a cd status, TR_ERR_SETUP or TR_ERR_STEPS */
    int np, nl;         /* particles, links */
    double dt, dt_max;  /* the step taken and the limit (absolute) */
    double seconds;     /* wall time of the stepping loop (median when repeated) */
    long steps;
    double length;      /* sheet: l = rows sqrt(3) r; cylinder: a_cells */
    double t_half;      /* sheet: half time (linear interpolation) */
    double dm_error;    /* sheet: |D_m/D_p - sqrt(3)| / sqrt(3) */
    double loss_error;  /* largest |M_t/M_inf - Crank| at the steps taken */
    double budget_error;/* |held + released - rounding - initial| / initial */
    double rounding;    /* s.rounding / initial at the end (0 in double) */
    long cg_iterations; /* implicit: total CG iterations; RKL2: total stages */
} tr_result;

int tradeoff_run_double(const tr_spec *spec, tr_result *result);
int tradeoff_run_float(const tr_spec *spec, tr_result *result);

#define TR_SQRT3 1.7320508075688772
#define TR_PI 3.14159265358979323846

/* The explicit limit of both scenes, A / (6 D_p): every free particle has
   six links of D_p (the fixed rows and rim take no step). */
static inline double tr_dt_max(double dp) { return dem_hex_cell_area(1.0) / (6 * dp); }

/* A run before it starts: particles, the time it runs to (sheet: Crank's
   half time for l; cylinder: tau_end), its step, steps and particle-passes
   (steps x particles x the passes of a step, sup_step_passes). particles is
   0 when the scene's size is invalid. */
typedef struct tr_estimate {
    double particles, length, t_end, dt, steps, work;
} tr_estimate;

static inline tr_estimate tr_estimate_of(const tr_spec *sp, int narrow) {
    tr_estimate e;
    double dm = TR_SQRT3 * sp->dp, dt_max = tr_dt_max(sp->dp);
    memset(&e, 0, sizeof e);
    if (sp->scene == TR_SHEET) {
        e.particles = (double)sp->resolution * sp->cols;
        e.length = sp->resolution * TR_SQRT3;
        e.t_end = cd_sheet_half_tau() * e.length * e.length / dm;
    } else {
        dem_disc d = dem_default_disc();
        int np = 0;
        d.radius = sp->resolution; d.disk_radius = 1.0;
        if (dem_disc_counts(&d, &np, NULL) != DEM_OK) np = 0;
        e.particles = np;
        e.length = sqrt(np * dem_hex_cell_area(1.0) / TR_PI);
        e.t_end = sp->tau_end * e.length * e.length / dm;
    }
    e.dt = sp->dt_mult * dt_max;
    if (sp->method == CD_EULER && e.dt > dt_max) e.dt = dt_max;
    e.steps = ceil(e.t_end / e.dt);
    e.work = e.steps * e.particles *
             sup_step_passes((cd_method)sp->method, e.dt, dt_max, narrow ? 1e-6 : 1e-12);
    return e;
}

#endif /* TRADEOFF_SCENE_API */

/* ---- part 2: the body (once per translation unit) --------------------------- */
#if defined(TR_RUN_NAME) && !defined(TRADEOFF_SCENE_BODY)
#define TRADEOFF_SCENE_BODY

#define TRS_SQRT3 TR_SQRT3
#define TRS_PI TR_PI
#define TRS_NARROW (sizeof(cd_real) < sizeof(double))
#define TRS_MAX_CURVE 1e12 /* steps a curve may hold (16 bytes each) */

typedef struct trs_scene {
    int np, nl;
    int *li, *lj;
    unsigned char *role;
    cd_real *c0;         /* initial concentrations (as rounded to cd_real) */
    double m_inf;        /* amount released from t = 0 to the steady state */
    double length;       /* l_cells (sheet) or a_cells (cylinder) */
} trs_scene;

static void trs_free(trs_scene *g) {
    free(g->li); free(g->lj); free(g->role); free(g->c0);
    memset(g, 0, sizeof *g);
}

/* The sheet: periodic sides, top row fixed at 0.5, bottom at 0.2, interior
   0.6. M_inf = sum over the free cells of A (c(0) - steady), the steady state
   linear between the centres of the fixed rows (with their cd_real values). */
static int trs_sheet(int rows, int cols, trs_scene *g) {
    const cd_real c1 = (cd_real)0.5, c2 = (cd_real)0.2, c0 = (cd_real)0.6;
    double area = (double)(cd_real)dem_hex_cell_area(1.0), y_bottom = 1.0, y_top = 1.0 + (rows - 1) * TRS_SQRT3;
    dem_hex h = dem_default_hex();
    double *x = NULL, *y = NULL;
    int *row = NULL, i, st;
    memset(g, 0, sizeof *g);
    h.rows = rows; h.cols = cols; h.radius = 1.0; h.periodic_x = 1;
    if ((st = dem_hex_counts(&h, &g->np, &g->nl)) != DEM_OK) return st;
    x = malloc(sizeof(double) * (size_t)g->np); y = malloc(sizeof(double) * (size_t)g->np);
    row = malloc(sizeof(int) * (size_t)g->np);
    g->li = malloc(sizeof(int) * (size_t)g->nl + 1); g->lj = malloc(sizeof(int) * (size_t)g->nl + 1);
    g->role = malloc((size_t)g->np); g->c0 = malloc(sizeof(cd_real) * (size_t)g->np);
    if (!x || !y || !row || !g->li || !g->lj || !g->role || !g->c0) st = DEM_ERR_CAPACITY;
    else st = dem_hex_build(&h, x, y, row, g->np, g->li, g->lj, g->nl);
    if (st == DEM_OK) {
        for (i = 0; i < g->np; ++i) {
            int top = row[i] == rows - 1, bottom = row[i] == 0;
            g->role[i] = top || bottom ? CD_FIXED : CD_FREE;
            g->c0[i] = top ? c1 : bottom ? c2 : c0;
            if (!top && !bottom)
                g->m_inf += area * ((double)c0 - ((double)c2 + ((double)c1 - (double)c2) * (y[i] - y_bottom) / (y_top - y_bottom)));
        }
        g->length = rows * TRS_SQRT3;
    }
    free(x); free(y); free(row);
    if (st) trs_free(g);
    return st;
}

/* The cylinder: the disc of radius R cut from the packing around a particle
   (dem.h's dem_disc_build), the rim (the particles that lost a neighbour in
   the cut) fixed at 0, the rest at 1; a = a_cells = sqrt(N A / pi). */
static int trs_cylinder(double R, trs_scene *g) {
    dem_disc spec = dem_default_disc();
    int i, n_rim = 0, st;
    double *x = NULL, *y = NULL, area = (double)(cd_real)dem_hex_cell_area(1.0);
    unsigned char *lost = NULL;
    memset(g, 0, sizeof *g);
    spec.radius = R; spec.disk_radius = 1.0;
    if ((st = dem_disc_counts(&spec, &g->np, &g->nl)) != DEM_OK) return st;
    x = malloc(sizeof(double) * (size_t)g->np + 1); y = malloc(sizeof(double) * (size_t)g->np + 1);
    lost = malloc((size_t)g->np + 1);
    g->li = malloc(sizeof(int) * (size_t)g->nl + 1); g->lj = malloc(sizeof(int) * (size_t)g->nl + 1);
    g->role = malloc((size_t)g->np + 1); g->c0 = malloc(sizeof(cd_real) * (size_t)g->np + 1);
    if (!x || !y || !lost || !g->li || !g->lj || !g->role || !g->c0) { st = DEM_ERR_CAPACITY; goto out; }
    if ((st = dem_disc_build(&spec, x, y, lost, g->np, g->li, g->lj, g->nl)) != DEM_OK) goto out;
    for (i = 0; i < g->np; ++i) {
        g->role[i] = lost[i] ? CD_FIXED : CD_FREE;
        g->c0[i] = lost[i] ? (cd_real)0 : (cd_real)1;
        n_rim += lost[i] > 0;
    }
    g->m_inf = (g->np - n_rim) * area * 1.0;
    g->length = sqrt(g->np * dem_hex_cell_area(1.0) / TRS_PI);
out:
    free(x); free(y); free(lost);
    if (st) trs_free(g);
    return st;
}

/* The amount held by the non-fixed particles (cd_get_stats). */
static double trs_held(const cd_system *s) {
    cd_stats st;
    return cd_get_stats(s, &st) == CD_OK ? st.held : NAN;
}

/* One integration from the initial state. Times only the stepping loop (the
   losses are stored per step and compared with Crank afterwards). */
typedef struct trs_curve { long cap, n; double *t, *loss; } trs_curve;

static int trs_integrate(const trs_scene *g, const tr_spec *sp, cd_real *c, void *work, size_t work_bytes,
                         trs_curve *cv, tr_result *r, double *seconds) {
    cd_system s = cd_default_system();
    double dm = TRS_SQRT3 * sp->dp, t = 0, t_end, held0, loss_prev = 0, t_prev = 0, t0, dt;
    cd_method method = (cd_method)sp->method;
    int st;
    memcpy(c, g->c0, sizeof(cd_real) * (size_t)g->np);
    s.p.n = g->np; s.p.c = c; s.p.measure_all = (cd_real)dem_hex_cell_area(1.0); s.p.role = g->role;
    s.l.n = g->nl; s.l.i = g->li; s.l.j = g->lj; s.l.g_all = (cd_real)sp->dp;
    /* float: a relative CG residual of 1e-12 is below float resolution */
    s.cg_tol = TRS_NARROW ? 1e-6 : 1e-12;
    s.work = work; s.work_bytes = work_bytes;
    if ((st = cd_prepare(&s)) != CD_OK) return st;
    dt = (double)(cd_real)(sp->dt_mult * (double)s.dt_max);
    if (method == CD_EULER && dt > (double)s.dt_max) dt = (double)s.dt_max; /* never sub-cycle */
    r->dt = dt; r->dt_max = (double)s.dt_max;
    held0 = trs_held(&s);
    /* sheet: stop after the half crossing (safety bound at 20 x the expected
       half time); cylinder: land on tau_end exactly */
    t_end = sp->scene == TR_SHEET ? 20 * cd_sheet_half_tau() * g->length * g->length / dm
                                  : sp->tau_end * g->length * g->length / dm;
    cv->n = 0;
    r->steps = 0; r->cg_iterations = 0; r->t_half = 0;
    t0 = sup_now();
    while (t < t_end * (1 - 1e-12)) {
        double h = dt, loss;
        int last = 0;
        if (sp->scene == TR_CYLINDER && t + h >= t_end * (1 - 1e-12)) { h = t_end - t; last = 1; }
        if (r->steps >= cv->cap) { st = TR_ERR_STEPS; break; }
        if ((st = cd_advance(&s, method, (double)(cd_real)h)) != CD_OK) break;
        t = last ? t_end : t + (double)(cd_real)h;
        r->steps++;
        r->cg_iterations += s.last_iterations;
        loss = s.released / g->m_inf;
        cv->t[cv->n] = t; cv->loss[cv->n++] = loss;
        if (sp->scene == TR_SHEET && loss >= 0.5 && loss_prev < 0.5) {
            r->t_half = t_prev + (0.5 - loss_prev) / (loss - loss_prev) * (t - t_prev);
            break;
        }
        loss_prev = loss; t_prev = t;
    }
    *seconds = sup_now() - t0;
    if (st == CD_OK && sp->scene == TR_SHEET && r->t_half == 0) st = CD_ERR_INVALID_ARGUMENT;
    r->budget_error = fabs(trs_held(&s) + s.released - s.rounding - held0) / held0;
    r->rounding = s.rounding / held0;
    return st;
}

static int trs_cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int TR_RUN_NAME(const tr_spec *sp, tr_result *r) {
    trs_scene g;
    trs_curve cv;
    cd_real *c = NULL;
    void *work = NULL;
    size_t work_bytes;
    cd_system counts = cd_default_system();
    double dm = TRS_SQRT3 * sp->dp, times[16];
    long i;
    int st, k, nrep = sp->repeats < 1 ? 1 : sp->repeats > 16 ? 16 : sp->repeats;
    memset(r, 0, sizeof *r);
    memset(&cv, 0, sizeof cv);
    st = sp->scene == TR_SHEET ? trs_sheet(sp->resolution, sp->cols, &g) : trs_cylinder(sp->resolution, &g);
    if (st) { r->status = TR_ERR_SETUP; return r->status; }
    r->np = g.np; r->nl = g.nl; r->length = g.length;
    c = malloc(sizeof(cd_real) * (size_t)g.np);
    counts.p.n = g.np; counts.l.n = g.nl;
    work_bytes = cd_work_bytes(&counts, (cd_method)sp->method);
    work = malloc(work_bytes);
    {   /* room for every step (the explicit limit is tr_dt_max), checked before the conversion */
        double t_end = (sp->scene == TR_SHEET ? 20 * cd_sheet_half_tau() : sp->tau_end) * g.length * g.length / dm;
        double dt_min = sp->dt_mult * tr_dt_max(sp->dp) * (1 - 1e-3), cap;
        if (sp->dt_mult > 1 && sp->method == CD_EULER) dt_min = tr_dt_max(sp->dp) * (1 - 1e-3);
        cap = t_end / dt_min + 16;
        if (cap <= TRS_MAX_CURVE && cap <= (double)LONG_MAX / 2) {
            cv.cap = (long)cap;
            cv.t = malloc(sizeof(double) * (size_t)cv.cap);
            cv.loss = malloc(sizeof(double) * (size_t)cv.cap);
        }
    }
    if (!c || !work || !cv.t || !cv.loss) { r->status = TR_ERR_SETUP; goto done; }
    st = trs_integrate(&g, sp, c, work, work_bytes, &cv, r, &times[0]);
    if (st == CD_OK && times[0] < sp->min_seconds && nrep > 1) {
        tr_result again;
        for (k = 1; k < nrep && st == CD_OK; ++k) {
            again = *r;
            st = trs_integrate(&g, sp, c, work, work_bytes, &cv, &again, &times[k]);
        }
        qsort(times, (size_t)nrep, sizeof times[0], trs_cmp_double);
        r->seconds = times[nrep / 2];
    } else {
        r->seconds = times[0];
    }
    r->status = st;
    if (st != CD_OK) goto done;
    /* the errors, from the stored curve (outside the timing) */
    r->loss_error = 0;
    for (i = 0; i < cv.n; ++i) {
        double tau = dm * cv.t[i] / (g.length * g.length), e;
        e = fabs(cv.loss[i] - (sp->scene == TR_SHEET ? cd_sheet_loss(tau, 1e-14) : cd_cylinder_loss(tau, 1e-12)));
        if (e > r->loss_error) r->loss_error = e;
    }
    if (sp->scene == TR_SHEET) {
        double dm_meas = cd_sheet_half_tau() * g.length * g.length / r->t_half;
        r->dm_error = fabs(dm_meas / sp->dp - TRS_SQRT3) / TRS_SQRT3;
    }
done:
    free(c); free(work); free(cv.t); free(cv.loss);
    trs_free(&g);
    return r->status;
}

#endif /* TR_RUN_NAME body */
