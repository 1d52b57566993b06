/* tradeoff_fluid_scene.h - the two test flows of examples/tradeoff_fluid,
   compiled once per precision.

   lbm.h has an include guard and one LBM_REAL per translation unit, so the
   double and float runs live in two translation units (tradeoff_fluid.c and
   tradeoff_fluid_float.c) that both include this file after lbm.h:

     part 1 (always): the run description and result shared by both units,
            and the prototypes of the two runners;
     part 2 (only when TF_RUN_NAME is defined): the scene bodies, which define
            the one extern function TF_RUN_NAME (tradeoff_fluid_run_double or
            tradeoff_fluid_run_float) with everything else static.

   Only the public API of lbm.h is used (lbm_attach, lbm_init_*, lbm_step and
   the populations of a cell: the Taylor-Green start writes them with
   lbm_set_populations, the Poiseuille convergence check reads them with
   lbm_populations). The analytic answers and the errors
   are computed in double in both units.

   THE TWO FLOWS (lattice units inside, dx = dt = 1; see tradeoff_fluid.c for
   the physical units and the derivation of the wall slip)
   - Poiseuille: N fluid rows between two rows of LBM_SOLID cells (half-way
     bounce-back walls at y = 1/2 and N + 1/2 in cell units of the fluid
     rows), x periodic over spec->nx columns, Guo body force
     F = 8 nu u_max / N^2 with u_max = Re nu / N, from rest to steady state.
   - Taylor-Green: an N x N periodic box, k = 2 pi / N,
     u = u0 (-cos kx sin ky, sin kx cos ky) exp(-2 nu k^2 t),
     p = -(rho0 u0^2 / 4)(cos 2kx + cos 2ky) exp(-4 nu k^2 t), u0 = Re nu / N,
     run to the integer step nearest t_end = 1/(2 nu k^2) (the amplitude has
     fallen by 1/e), compared at that step.
*/

/* ---- part 1: the interface ------------------------------------------------- */
#ifndef TRADEOFF_FLUID_SCENE_API
#define TRADEOFF_FLUID_SCENE_API

enum { TF_POISEUILLE = 0, TF_TAYLOR_GREEN = 1 };
/* how the Poiseuille run ended */
enum { TF_END_STEADY = 0, TF_END_STALLED = 1, TF_END_CAP = 2 };

typedef struct tf_spec {
    int scene;          /* TF_POISEUILLE or TF_TAYLOR_GREEN */
    int collision;      /* LBM_BGK or LBM_TRT */
    double magic;       /* TRT Lambda */
    int n;              /* cells across: channel width H (fluid rows) or box side */
    int nx;             /* Poiseuille: columns of the periodic strip */
    double tau;         /* relaxation time (tau+ for TRT) */
    double re;          /* Reynolds number: u_max N / nu (Poiseuille), u0 N / nu (Taylor-Green) */
    double steady_tol;  /* Poiseuille: stop when the estimated distance to steady < tol u_max */
    double max_t1;      /* Poiseuille: give up after this many slowest-mode times T1 */
    int tg_neq;         /* Taylor-Green: start with the non-equilibrium part of f (1) or f^eq only (0) */
    double min_seconds; /* runs shorter than this are repeated ... */
    int repeats;        /* ... this many times in all, and the median kept */
} tf_spec;

typedef struct tf_result {
    int status;         /* LBM_OK, an lbm status, or -100 (set-up failed) */
    long steps;         /* lattice steps of the (last) run */
    long cells;         /* cells of the grid */
    double seconds;     /* wall time of the stepping loop (median when repeated) */
    double error;       /* the scene's error (see tradeoff_fluid.c) */
    double u_lat;       /* lattice velocity scale: u_max or u0 */
    double mach;        /* u_lat / c_s */
    double slip;        /* Poiseuille: mean (u - u_analytic) / u_max over the rows */
    double remaining;   /* Poiseuille: estimated distance to steady at the end / u_max */
    int end;            /* Poiseuille: TF_END_* */
} tf_result;

int tradeoff_fluid_run_double(const tf_spec *spec, tf_result *result);
int tradeoff_fluid_run_float(const tf_spec *spec, tf_result *result);

#endif /* TRADEOFF_FLUID_SCENE_API */

/* ---- part 2: the body (once per translation unit) --------------------------- */
#if defined(TF_RUN_NAME) && !defined(TRADEOFF_FLUID_SCENE_BODY)
#define TRADEOFF_FLUID_SCENE_BODY

#define TFS_PI 3.14159265358979323846

typedef struct tfs_grid {
    lbm_grid g;
    unsigned char *type;
    double *prof, *prev; /* Poiseuille: profile of column 0 now and at the last check */
} tfs_grid;

static void tfs_free(tfs_grid *t) {
    free(t->g.work); free(t->type); free(t->prof); free(t->prev);
    memset(t, 0, sizeof *t);
}

static int tfs_make(tfs_grid *t, int nx, int ny, int walls) {
    size_t bytes = lbm_work_bytes(nx, ny), n = lbm_cells(nx, ny);
    int x;
    memset(t, 0, sizeof *t);
    if (!bytes) return -100;
    t->g = lbm_default_grid();
    t->g.work_bytes = bytes;
    t->g.work = calloc(bytes, 1);
    t->prof = (double *)calloc((size_t)ny, sizeof(double));
    t->prev = (double *)calloc((size_t)ny, sizeof(double));
    if (walls) t->type = (unsigned char *)calloc(n, 1);
    if (!t->g.work || !t->prof || !t->prev || (walls && !t->type)) { tfs_free(t); return -100; }
    if (walls)
        for (x = 0; x < nx; ++x) t->type[x] = t->type[(size_t)x + (size_t)nx * (size_t)(ny - 1)] = LBM_SOLID;
    if (lbm_attach(&t->g, nx, ny, t->type) != LBM_OK) { tfs_free(t); return -100; }
    return 0;
}

/* u_x of column 0, rows 1..ny-2, from the stored (post-collision) populations:
   rho u = sum c_x f - F/2 (as lbm_moments) */
static void tfs_profile(const lbm_grid *g, double *prof) {
    int y;
    for (y = 1; y < g->ny - 1; ++y) {
        size_t c = (size_t)g->nx * (size_t)y;
        double rho = 0, jx;
        lbm_real f[9];
        int i;
        lbm_populations(g, (long)c, f);
        for (i = 0; i < 9; ++i) rho += (double)f[i];
        jx = (double)f[1] - (double)f[3] + (double)f[5] - (double)f[6] - (double)f[7] + (double)f[8];
        prof[y] = (jx - 0.5 * (double)g->force[0]) / rho;
    }
}

/* Poiseuille from rest to steady state. Every `check` steps the profile of
   column 0 is compared with the one `check` steps before: d = max |change| /
   u_max. The slowest mode decays like exp(-t/T1), T1 = N^2 / (pi^2 nu), so
   the distance still to go is about d r / (1 - r), r = exp(-check/T1). The
   run stops when that estimate is below steady_tol (steady), or, after 2 T1,
   when d is above 0.6 of its value 10 checks (one T1) before (stalled: exact
   arithmetic would have cut it by e^-1 = 0.37; rounding noise, float), or
   after max_t1 T1 (cap). */
static int tfs_poiseuille_once(const tf_spec *sp, tfs_grid *t, tf_result *r, double *seconds) {
    lbm_grid *g = &t->g;
    int n = sp->n, y, st = LBM_OK, nchk = 0;
    double nu = (sp->tau - 0.5) / 3, umax = sp->re * nu / n, F = 8 * nu * umax / ((double)n * n);
    double T1 = (double)n * n / (TFS_PI * TFS_PI * nu), rr, ring[10], t0;
    long check = (long)(T1 / 10), limit = (long)ceil(sp->max_t1 * T1), s = 0;
    if (check < 1) check = 1;
    rr = exp(-(double)check / T1);
    g->collision = sp->collision;
    g->tau = (lbm_real)sp->tau;
    g->magic = (lbm_real)sp->magic;
    g->force[0] = (lbm_real)F;
    g->force[1] = 0;
    lbm_init_uniform(g, 1, 0, 0);
    g->steps = 0;
    for (y = 0; y < g->ny; ++y) t->prev[y] = 0;
    r->end = TF_END_CAP;
    r->remaining = HUGE_VAL;
    t0 = sup_now();
    while (s < limit) {
        long k;
        double d = 0;
        for (k = 0; k < check && st == LBM_OK; ++k) st = lbm_step(g);
        if (st != LBM_OK) break;
        s += check;
        tfs_profile(g, t->prof);
        for (y = 1; y < g->ny - 1; ++y) {
            double e = fabs(t->prof[y] - t->prev[y]) / umax;
            if (!(e <= d)) d = e; /* NaN propagates */
            t->prev[y] = t->prof[y];
        }
        r->remaining = d * rr / (1 - rr);
        if (r->remaining < sp->steady_tol) { r->end = TF_END_STEADY; break; }
        if (nchk >= 10 && s > 2 * T1 && !(d < 0.6 * ring[nchk % 10])) { r->end = TF_END_STALLED; break; }
        ring[nchk % 10] = d;
        nchk++;
    }
    *seconds = sup_now() - t0;
    r->steps = s;
    r->u_lat = umax;
    if (st == LBM_OK) {
        double emax = 0, esum = 0;
        tfs_profile(g, t->prof);
        for (y = 1; y < g->ny - 1; ++y) {
            double yy = y - 0.5, ua = F / (2 * nu) * yy * (n - yy), e = t->prof[y] - ua;
            if (!(fabs(e) <= emax)) emax = fabs(e);
            esum += e;
        }
        r->error = emax / umax;
        r->slip = esum / n / umax;
    }
    return st;
}

/* Taylor-Green: set the start, then step to the integer step nearest t_end. */
static void tfs_tg_start(const tf_spec *sp, lbm_grid *g, double u0, double k) {
    int n = sp->n, x, y, i;
    double taup = sp->tau;
    for (y = 0; y < n; ++y)
        for (x = 0; x < n; ++x) {
            size_t c = (size_t)x + (size_t)n * (size_t)y;
            double ux = -u0 * cos(k * x) * sin(k * y), uy = u0 * sin(k * x) * cos(k * y);
            double rho = 1 - 3 * u0 * u0 / 4 * (cos(2 * k * x) + cos(2 * k * y));
            double sxy = u0 * k * sin(k * x) * sin(k * y); /* d_x u_x = -d_y u_y; d_x u_y + d_y u_x = 0 */
            double usq = 1.5 * (ux * ux + uy * uy);
            lbm_real fc[9];
            for (i = 0; i < 9; ++i) {
                double cx = lbm_cx(i), cy = lbm_cy(i), w = (double)lbm_weight(i), cu = cx * ux + cy * uy;
                double f = w * rho * (1 + 3 * cu + 4.5 * cu * cu - usq);
                /* post-collision non-equilibrium part (Chapman-Enskog, even, relaxes with tau+):
                   f* - f^eq = -(tau+ - 1) (w / c_s^2) rho Q_i : grad u,  Q_i : grad u = (cx^2 - cy^2) sxy */
                if (sp->tg_neq) f -= (taup - 1) * 3 * w * rho * (cx * cx - cy * cy) * sxy;
                fc[i] = (lbm_real)f;
            }
            lbm_set_populations(g, (long)c, fc);
        }
}

static int tfs_tg_once(const tf_spec *sp, tfs_grid *t, tf_result *r, double *seconds) {
    lbm_grid *g = &t->g;
    int n = sp->n, x, y, st = LBM_OK;
    double nu = (sp->tau - 0.5) / 3, u0 = sp->re * nu / n, k = 2 * TFS_PI / n, t_end = 1 / (2 * nu * k * k), t0;
    long steps = (long)floor(t_end + 0.5), s;
    if (steps < 1) steps = 1;
    g->collision = sp->collision;
    g->tau = (lbm_real)sp->tau;
    g->magic = (lbm_real)sp->magic;
    g->force[0] = g->force[1] = 0;
    tfs_tg_start(sp, g, u0, k);
    g->steps = 0;
    t0 = sup_now();
    for (s = 0; s < steps && st == LBM_OK; ++s) st = lbm_step(g);
    *seconds = sup_now() - t0;
    r->steps = s;
    r->u_lat = u0;
    if (st == LBM_OK) {
        double decay = exp(-2 * nu * k * k * (double)steps), e2 = 0, a2 = 0;
        for (y = 0; y < n; ++y)
            for (x = 0; x < n; ++x) {
                size_t c = (size_t)x + (size_t)n * (size_t)y;
                double rho = 0, jx = 0, jy = 0, ux, uy, ax, ay;
                lbm_real f[9];
                int i;
                lbm_populations(g, (long)c, f);
                for (i = 0; i < 9; ++i) {
                    double v = (double)f[i];
                    rho += v; jx += lbm_cx(i) * v; jy += lbm_cy(i) * v;
                }
                ux = jx / rho; uy = jy / rho;
                ax = -u0 * decay * cos(k * x) * sin(k * y);
                ay = u0 * decay * sin(k * x) * cos(k * y);
                e2 += (ux - ax) * (ux - ax) + (uy - ay) * (uy - ay);
                a2 += ax * ax + ay * ay;
            }
        r->error = sqrt(e2 / a2);
    }
    return st;
}

static int tfs_cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int TF_RUN_NAME(const tf_spec *sp, tf_result *r) {
    tfs_grid t;
    double times[16];
    int st, k, nrep = sp->repeats < 1 ? 1 : sp->repeats > 16 ? 16 : sp->repeats;
    int pois = sp->scene == TF_POISEUILLE;
    memset(r, 0, sizeof *r);
    if (pois) st = tfs_make(&t, sp->nx, sp->n + 2, 1);
    else st = tfs_make(&t, sp->n, sp->n, 0);
    if (st) { r->status = -100; return r->status; }
    r->cells = (long)lbm_cells(t.g.nx, t.g.ny);
    st = pois ? tfs_poiseuille_once(sp, &t, r, &times[0]) : tfs_tg_once(sp, &t, r, &times[0]);
    if (st == LBM_OK && times[0] < sp->min_seconds && nrep > 1) {
        tf_result again;
        for (k = 1; k < nrep && st == LBM_OK; ++k) {
            again = *r;
            st = pois ? tfs_poiseuille_once(sp, &t, &again, &times[k]) : tfs_tg_once(sp, &t, &again, &times[k]);
        }
        if (st == LBM_OK) { /* the repeats are the same run (deterministic): only the time differs */
            qsort(times, (size_t)nrep, sizeof times[0], tfs_cmp_double);
            r->seconds = times[nrep / 2];
        }
    } else {
        r->seconds = times[0];
    }
    r->mach = r->u_lat / sqrt(1.0 / 3.0);
    r->status = st;
    tfs_free(&t);
    return st;
}

#endif /* TF_RUN_NAME body */
