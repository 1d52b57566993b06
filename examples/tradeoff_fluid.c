/* tradeoff_fluid.c - speed against accuracy for the fluid (issue 6): BGK
   against TRT, float against double, grid resolution and tau against the
   error of two test flows with an analytic answer (lbm.h, D2Q9).

   THE FLOWS (lattice units dx = dt = 1 inside lbm.h)
     poiseuille    N fluid rows between two rows of LBM_SOLID cells (half-way
                   bounce-back walls), a periodic strip of --nx columns, Guo
                   body force F = 8 nu u_max / N^2, from rest to steady state.
                   error: max_y |u(y) - u_a(y)| / u_max, u_a = F/(2 nu) y (N - y)
                   with y = j - 1/2 the distance of fluid row j from the wall.
     taylor-green  an N x N periodic box, k = 2 pi / N, the decaying vortex
                   u = u0 (-cos kx sin ky, sin kx cos ky) exp(-2 nu k^2 t)
                   with its pressure (density) field, run to the step nearest
                   t_end = 1/(2 nu k^2) (the amplitude falls by 1/e).
                   error: the relative L2 error of the velocity field there,
                   sqrt(sum |u - u_a|^2 / sum |u_a|^2).

   THE SAME PHYSICAL FLOW AT EVERY N AND TAU (diffusive scaling). Each flow
   has a fixed Reynolds number Re (--re-poiseuille, u_max H / nu, and --re-tg,
   u0 L / nu with L the box side; both 10 by default), so the lattice
   velocity is u = Re nu / N with nu = (tau - 1/2)/3: refining the grid or
   lowering tau lowers the Mach number. In the scene's own units (H or L = 1,
   nu = 1) the cell is dx = 1/N and the lattice step
       dt = (tau - 1/2) / (3 N^2)       (in H^2/nu or L^2/nu)
   which is the `dt` column of the CSV (tau = 1/2 + 3 N^2 dt).

   THE WALL SLIP OF BOUNCE-BACK (derived in the linear steady regime; the
   derivation is in the report of issue 6 and summarised here). In steady,
   x-invariant flow every TRT population pair (c_x = 1, c_y = s) satisfies the
   bulk recurrence exactly with a parabolic u: n+ = -3 w tau+ s u', the odd
   non-equilibrium part constant, and the momentum sum gives nu u'' = -F for
   any tau+, tau-. Half-way bounce-back at the first fluid row asks that the
   bulk solution extended to the ghost row 0 stream into row 1 what row 1
   reflects; this closes as
       u(0) + u(1) = u'' (1/2 - 4 Lambda / 3),   Lambda = (tau+ - 1/2)(tau- - 1/2)
   so the profile is the exact parabola shifted by the constant slip
       u_s = F (16 Lambda - 3) / (24 nu),   u_s / u_max = (16 Lambda - 3) / (3 N^2).
   TRT with Lambda = 3/16 has no slip (exact); TRT with Lambda = 1/4 has
   1/(3 N^2); BGK (tau- = tau+) has Lambda = (tau - 1/2)^2: -1/N^2 near
   tau = 1/2, 0 at tau = 1/2 + sqrt(3)/4 = 0.933, 1/(3 N^2) at tau = 1,
   11/N^2 at tau = 2. The error of the poiseuille scene is |u_s|/u_max to
   round-off in double; the program prints the largest deviation of the
   measured error from this formula over the double runs.

   THE SHEAR-WAVE DECAY ERROR (taylor-green). The linear D2Q9 TRT operator
   (von Neumann analysis: the eigenvalue of the shear mode of
   diag(exp(-i K.c_i)) x collision, computed for this issue) decays a mode of
   wavenumber (k, k) at a rate whose relative viscosity error is, to leading
   order,
       dnu / nu = (k^2 / 3) (2 (tau+ - 1/2)^2 - Lambda),   k = 2 pi / N,
   within 1-3 % at N = 64 (the program prints measured / this for the
   double runs with N >= 32). So BGK (Lambda = (tau - 1/2)^2) is off by
   +(tau - 1/2)^2 k^2 / 3 and turns fourth order as tau -> 1/2; TRT with a
   fixed Lambda has a zero at tau+ = 1/2 + sqrt(Lambda / 2) (0.854 for 1/4,
   0.806 for 3/16) and -Lambda k^2 / 3 as tau+ -> 1/2. At t_end the velocity
   error is |dnu / nu| (2 nu k^2 t_end = 1). On top of it comes the
   compressibility (Mach) error, u0^2 = (Re nu / N)^2: at Re = 1 the
   measured errors are this formula (ratio 0.99 .. 1.28 over N >= 32); at the
   default Re = 10 they scatter around it (0.77 .. 9), largest where the
   leading term is small, and at Ma ~ 1 (N = 8, tau = 2) the run is wrong by
   O(1) without failing. (Poiseuille has no Mach error: it is unidirectional,
   and its double errors are the same for Re = 1 and 10 to all digits.)
   Starting from f^eq alone (--tg-eq) adds an initial-layer error of up to
   ~ k^2 / 6 as tau -> 1/2 (1.6e-3 at N = 64, tau = 0.6, Re = 1: 50 x the
   error with the default start; none at tau = 1, where BGK's post-collision
   state is f^eq anyway); the default start adds the Chapman-Enskog
   non-equilibrium part -(tau+ - 1)(w_i / c_s^2) rho Q_i : grad u to the
   stored (post-collision) populations.

   STEADY STATE: every T1/10 steps (T1 = N^2/(pi^2 nu), the decay time of the
   slowest mode) the profile is compared with the previous check; the distance
   still to go is estimated as d r / (1 - r), d the largest change / u_max,
   r = exp(-check / T1). The run stops when that is below --steady-tol (1e-7,
   100 x below the smallest error target), or, after 2 T1, when d is above 0.6
   of its value one T1 (10 checks) earlier ("stalled": exact arithmetic cuts
   it by e^-1 = 0.37 per T1; this is float's rounding noise), or after
   --max-t1 (40) T1. The wall time includes the checks.

   FLOAT: lbm.h stores the full populations f_i ~ w_i (4/9, 1/9, 1/36), not
   their deviations from w_i (checked: lbm_init_* writes f^eq, the collision
   works on f), so float resolves a population to ulp(1/9) = 7.5e-9, a
   relative eps = 6.7e-8, while the flow lives in deviations of order 3 w_i u.
   Near a steady state the step moves the slowest mode by 1/T1 of its
   remaining amplitude; once that move is below half an ulp the state stops
   converging (and wanders), so the float floor is of order
       c eps T1 / (6 u),   c mostly 0.03 .. 0.13 (0.004 .. 0.5 over the 14
                           default runs where the bound exceeds 1e-4),
   T1 = N^2 / (pi^2 nu) steps (poiseuille; taylor-green: its t_end), u the
   lattice velocity: ~ N^3 / (Re nu^2), rising with N and falling with tau.
   At N = 64, tau = 1 it is 2.4e-3, 2.4e-4, 1.2e-4 for Re = 1, 10, 100 (float
   TRT 3/16, exact in double; long runs). Where the bound is below ~1e-5
   (N <= 32, large tau) float still ends at 7e-7 .. 2e-5: the level at which
   the run stalls (a long float run at N = 8, tau = 2 wanders between 1.3e-7
   and 1.6e-6). The floor only shows where the scheme's own error is
   smaller: TRT 3/16 on Poiseuille everywhere, BGK tau = 0.51 on Taylor-
   Green. Storing f_i - w_i would shrink eps by about 1/(3u) (an estimate,
   not measured here). The program prints how much faster a float step is
   than a double one; little, since these grids fit in cache and the
   4-column Poiseuille strip runs half its cells through the general path
   (edge columns, wall rows); bench_lbm measures float on large,
   memory-bound grids.

   Wall time: sup_now() around the stepping loop only (set-up and error
   evaluation outside, the convergence checks inside); runs shorter than
   --min-seconds are repeated and the median of --repeats kept. Runs whose
   estimated cost (cells x steps) exceeds --max-updates are skipped (listed on
   stderr).

   Checks (before any run; exit code 2 with one sentence naming the options
   and values): every number against the range --help prints; the names in
   --scenes, --methods, --precisions; no run of more than 1e15 steps (its
   counts would not fit); the whole sweep's estimated cell updates at most
   TF_WORK_LIMIT = 2e10 (about 30 x the default sweep) unless --force. The
   CSV, the figures and stdout are checked when closed: a write that fails
   (a full disk, /dev/full) is named on stderr and the exit code is 1.

   Outputs (in --out, default out/): tradeoff_fluid.csv (header
   scene,method,precision,resolution,dt,seconds,error; one row per run),
   tradeoff_fluid.svg (poiseuille) and tradeoff_fluid_tg.svg (taylor-green):
   error against wall time, log-log, all runs as faint dots and the Pareto
   front of each method and precision; on stdout the error of every run by
   N and tau, the fastest run per error target (1e-2 .. 1e-5) and the float
   floors. Run with --help for the options; --quick for a small sweep.
*/
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../lbm.h"
#include "support/cli.h"
#include "support/fs.h"
#include "support/progress.h"
#include "support/svg.h"

#define TF_RUN_NAME tradeoff_fluid_run_double
#include "tradeoff_fluid_scene.h"

#define N_METHODS 3
#define MAX_LIST 32

static const char *const method_names[N_METHODS] = {"bgk", "trt", "trt-3/16"};
static const int method_coll[N_METHODS] = {LBM_BGK, LBM_TRT, LBM_TRT};
static const double method_magic[N_METHODS] = {0.25, 0.25, 3.0 / 16.0};
static const char *const precision_names[2] = {"double", "float"};
static const char *const scene_names[2] = {"poiseuille", "taylor-green"};

typedef struct record {
    int scene, method, precision, n;
    double tau, dt, seconds, error, mach, slip, remaining;
    int status, end;
    long steps;
} record;

typedef struct options {
    const char *out, *scenes, *methods, *precisions;
    int np[MAX_LIST], n_np, ntg[MAX_LIST], n_ntg, nx, repeats, quick, tg_eq;
    double taus[MAX_LIST];
    int n_taus;
    double re_p, re_tg, steady_tol, max_t1, max_updates, min_seconds;
    int force;
} options;

#define TF_WORK_LIMIT 2e10 /* estimated cell updates of the whole sweep, without --force */
#define TF_MAX_STEPS 1e15  /* steps of one run, always */

/* estimated cell updates of a run (for the skip rule and the progress line):
   Poiseuille ln(1.3 / tol) T1 (17 T1 for 1e-7; float stalls earlier) */
static double est_updates(const options *o, int scene, int n, double tau) {
    double nu = (tau - 0.5) / 3;
    if (scene == TF_POISEUILLE) {
        double T1 = (double)n * n / (9.8696044 * nu), m = log(1.3 / o->steady_tol);
        if (m < 1) m = 1;
        if (m > o->max_t1) m = o->max_t1;
        return (double)o->nx * (n + 2) * (m * T1 + 1);
    } else {
        double k = 2 * 3.14159265358979323846 / n;
        return (double)n * n * (1 / (2 * nu * k * k) + 1);
    }
}

/* the most lattice steps a run may take: Poiseuille --max-t1 T1, Taylor-Green its t_end */
static double est_steps(const options *o, int scene, int n, double tau) {
    double nu = (tau - 0.5) / 3, k = 2 * 3.14159265358979323846 / n;
    return scene == TF_POISEUILLE ? o->max_t1 * (double)n * n / (9.8696044 * nu) : 1 / (2 * nu * k * k) + 1;
}

/* ---- the figure --------------------------------------------------------------- */

static void faint(const char *hex, double keep, char *out, size_t cap) {
    unsigned v = (unsigned)strtoul(hex + 1, NULL, 16);
    int rgb[3], k;
    rgb[0] = (int)(v >> 16 & 255); rgb[1] = (int)(v >> 8 & 255); rgb[2] = (int)(v & 255);
    for (k = 0; k < 3; ++k) rgb[k] = (int)(255 - keep * (255 - rgb[k]) + 0.5);
    snprintf(out, cap, "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
}

static int by_time(const void *a, const void *b) {
    const record *x = *(const record *const *)a, *y = *(const record *const *)b;
    if (x->seconds != y->seconds) return x->seconds < y->seconds ? -1 : 1;
    return x->error < y->error ? -1 : x->error > y->error;
}

static int usable(const record *r) { return r->status == LBM_OK && r->error > 0 && r->seconds > 0; }

/* the front of one method and precision: sorted by time, a run is on it when
   its error is below that of every faster run */
static int pareto(const record *recs, int n, int scene, int method, int precision, const record **front) {
    const record **all = (const record **)malloc(sizeof(*all) * (size_t)(n > 0 ? n : 1));
    int i, m = 0, nf = 0;
    double best = HUGE_VAL;
    if (!all) return 0;
    for (i = 0; i < n; ++i)
        if (recs[i].scene == scene && recs[i].method == method && recs[i].precision == precision && usable(&recs[i]))
            all[m++] = &recs[i];
    qsort(all, (size_t)m, sizeof *all, by_time);
    for (i = 0; i < m; ++i)
        if (all[i]->error < best) { best = all[i]->error; front[nf++] = all[i]; }
    free(all);
    return nf;
}

static int write_svg(const char *dir, const char *name, const char *title, const char *ylabel,
                     const record *recs, int n, int scene) {
    sup_plot p;
    const record **front = (const record **)malloc(sizeof(*front) * (size_t)(n > 0 ? n : 1));
    double *x = (double *)malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    double *y = (double *)malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    char path[1024], label[64], light[16];
    int m, pr, i, nf, nd, st, any = 0;
    if (!front || !x || !y) { free(front); free(x); free(y); return 1; }
    sup_plot_init(&p, title, "wall time of the run / s", ylabel);
    p.width = 820; p.height = 560;
    p.logx = 1; p.logy = 1;
    for (pr = 0; pr < 2; ++pr)
        for (m = 0; m < N_METHODS; ++m) {
            for (i = 0, nd = 0; i < n; ++i)
                if (recs[i].scene == scene && recs[i].method == m && recs[i].precision == pr && usable(&recs[i])) {
                    x[nd] = recs[i].seconds; y[nd++] = recs[i].error;
                }
            if (!nd) continue;
            faint(sup_palette(m), 0.35, light, sizeof light);
            st = sup_plot_dots(&p, nd, x, y, light, NULL);
            if (st >= 0) p.series[st].radius = pr ? 2.0 : 2.6;
            any = 1;
        }
    for (pr = 0; pr < 2; ++pr)
        for (m = 0; m < N_METHODS; ++m) {
            nf = pareto(recs, n, scene, m, pr, front);
            if (!nf) continue;
            for (i = 0; i < nf; ++i) { x[i] = front[i]->seconds; y[i] = front[i]->error; }
            snprintf(label, sizeof label, "%s, %s", method_names[m], precision_names[pr]);
            st = sup_plot_line(&p, nf, x, y, sup_palette(m), label);
            if (st >= 0) { p.series[st].dash = pr ? SUP_DASHED : SUP_SOLID; p.series[st].width = pr ? 1.6 : 2.0; }
            st = sup_plot_dots(&p, nf, x, y, sup_palette(m), NULL);
            if (st >= 0) p.series[st].radius = pr ? 2.2 : 3.0;
        }
    p.legend = SUP_LEGEND_AUTO;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    st = any ? sup_plot_write(&p, path) : 0;
    if (st) fprintf(stderr, "tradeoff_fluid: cannot write %s\n", path);
    else if (any) printf("tradeoff_fluid: wrote %s\n", path);
    sup_plot_free(&p);
    free(front); free(x); free(y);
    return st ? 1 : 0;
}

/* ---- the tables ---------------------------------------------------------------- */

static void describe(const record *r, char *buf, size_t cap) {
    snprintf(buf, cap, "%s %s N=%d tau=%g (Ma %.2g)", method_names[r->method], precision_names[r->precision], r->n,
             r->tau, r->mach);
}

/* the fastest run of each method and precision per target: seconds (N, tau) */
static void print_targets_by_method(const record *recs, int n) {
    static const double targets[4] = {1e-2, 1e-3, 1e-4, 1e-5};
    int t, sc, i, m, pr;
    char cell[48];
    printf("\nfastest run of each method and precision per target: seconds (N/tau); '-' not reached\n");
    printf("%-12s %-7s", "flow", "target");
    for (m = 0; m < N_METHODS; ++m)
        for (pr = 0; pr < 2; ++pr) {
            snprintf(cell, sizeof cell, "%s %s", method_names[m], precision_names[pr]);
            printf("  %-18s", cell);
        }
    printf("\n");
    for (sc = 0; sc < 2; ++sc) {
        int seen = 0;
        for (i = 0; i < n; ++i) seen |= recs[i].scene == sc && usable(&recs[i]);
        if (!seen) continue;
        for (t = 0; t < 4; ++t) {
            printf("%-12s %-7.0e", scene_names[sc], targets[t]);
            for (m = 0; m < N_METHODS; ++m)
                for (pr = 0; pr < 2; ++pr) {
                    const record *best = NULL;
                    for (i = 0; i < n; ++i) {
                        const record *r = &recs[i];
                        if (r->scene == sc && r->method == m && r->precision == pr && usable(r) &&
                            r->error <= targets[t] && (!best || r->seconds < best->seconds))
                            best = r;
                    }
                    if (best) snprintf(cell, sizeof cell, "%.2g s (%d/%g)", best->seconds, best->n, best->tau);
                    else snprintf(cell, sizeof cell, "-");
                    printf("  %-18s", cell);
                }
            printf("\n");
        }
    }
}

static void print_targets(const record *recs, int n) {
    static const double targets[4] = {1e-2, 1e-3, 1e-4, 1e-5};
    int t, sc, i;
    char buf[128];
    printf("\nfastest run reaching each error target:\n");
    printf("%-7s  %-12s  %-44s  %10s  %9s\n", "target", "flow", "fastest run (method precision N tau)", "seconds",
           "error");
    for (sc = 0; sc < 2; ++sc) {
        int seen = 0;
        for (i = 0; i < n; ++i) seen |= recs[i].scene == sc && usable(&recs[i]);
        if (!seen) continue;
        for (t = 0; t < 4; ++t) {
            const record *best = NULL, *closest = NULL;
            for (i = 0; i < n; ++i) {
                if (recs[i].scene != sc || !usable(&recs[i])) continue;
                if (recs[i].error <= targets[t] && (!best || recs[i].seconds < best->seconds)) best = &recs[i];
                if (!closest || recs[i].error < closest->error) closest = &recs[i];
            }
            if (best) {
                describe(best, buf, sizeof buf);
                printf("%-7.0e  %-12s  %-44s  %10.3g  %9.2e\n", targets[t], scene_names[sc], buf, best->seconds,
                       best->error);
            } else {
                describe(closest, buf, sizeof buf);
                printf("%-7.0e  %-12s  not reached; smallest error: %s, %.3g s, %.2e\n", targets[t], scene_names[sc],
                       buf, closest->seconds, closest->error);
            }
        }
    }
}

/* error of every run: one line per flow, method, precision and tau, one column per N */
static void print_matrix(const record *recs, int n, int sc, const int *ns, int nn, const double *taus, int nt) {
    int m, pr, ti, ni, i;
    printf("\n%s: error by N (columns) for each method, precision, tau; '-' skipped, 'x' failed, "
           "'s' stalled (float), '>' hit --max-t1\n", scene_names[sc]);
    printf("%-9s %-6s %5s", "method", "prec", "tau");
    for (ni = 0; ni < nn; ++ni) printf("  %9d", ns[ni]);
    printf("\n");
    for (m = 0; m < N_METHODS; ++m)
        for (pr = 0; pr < 2; ++pr)
            for (ti = 0; ti < nt; ++ti) {
                int any = 0;
                for (i = 0; i < n; ++i) any |= recs[i].scene == sc && recs[i].method == m && recs[i].precision == pr;
                if (!any) continue;
                printf("%-9s %-6s %5g", method_names[m], precision_names[pr], taus[ti]);
                for (ni = 0; ni < nn; ++ni) {
                    const record *r = NULL;
                    for (i = 0; i < n; ++i)
                        if (recs[i].scene == sc && recs[i].method == m && recs[i].precision == pr &&
                            recs[i].n == ns[ni] && recs[i].tau == taus[ti])
                            r = &recs[i];
                    if (!r) printf("  %9s", "-");
                    else if (r->status != LBM_OK) printf("  %9s", "x");
                    else printf("  %8.2e%c", r->error, r->end == TF_END_STALLED ? 's' : r->end == TF_END_CAP ? '>' : ' ');
                }
                printf("\n");
            }
}

/* the slip formula against the measured Poiseuille error (double runs) */
static void print_slip_check(const record *recs, int n_recs) {
    double worst = 0;
    int i, cnt = 0;
    for (i = 0; i < n_recs; ++i) {
        const record *r = &recs[i];
        double lam, pred;
        if (r->scene != TF_POISEUILLE || r->precision != 0 || r->status != LBM_OK) continue;
        lam = method_coll[r->method] == LBM_BGK ? (r->tau - 0.5) * (r->tau - 0.5) : method_magic[r->method];
        pred = (16 * lam - 3) / (3.0 * r->n * r->n);
        if (fabs(r->slip - pred) > worst) worst = fabs(r->slip - pred);
        cnt++;
    }
    if (cnt)
        printf("\npoiseuille, double: measured mean slip / u_max against (16 Lambda - 3)/(3 N^2): "
               "largest difference %.1e over %d runs\n", worst, cnt);
}

/* Taylor-Green against the leading shear-wave decay error of the linear D2Q9 TRT operator */
static void print_tg_check(const record *recs, int n_recs) {
    double lo = HUGE_VAL, hi = 0;
    int i, cnt = 0;
    for (i = 0; i < n_recs; ++i) {
        const record *r = &recs[i];
        double lam, p, kw, pred, q;
        if (r->scene != TF_TAYLOR_GREEN || r->precision != 0 || !usable(r) || r->n < 32) continue;
        p = r->tau - 0.5;
        lam = method_coll[r->method] == LBM_BGK ? p * p : method_magic[r->method];
        kw = 2 * 3.14159265358979323846 / r->n;
        pred = fabs(kw * kw / 3 * (2 * p * p - lam));
        if (pred < 1e-5) continue; /* near the zero of the leading term: the next order rules */
        q = r->error / pred;
        if (q < lo) lo = q;
        if (q > hi) hi = q;
        cnt++;
    }
    if (cnt)
        printf("taylor-green, double, N >= 32: measured error / |k^2 (2 (tau - 1/2)^2 - Lambda) / 3| "
               "from %.3g to %.3g over %d runs (1 when the Mach number is small)\n", lo, hi, cnt);
}

/* the double run of the same flow, method, N and tau as r */
static const record *double_twin(const record *recs, int n_recs, const record *r) {
    int j;
    for (j = 0; j < n_recs; ++j) {
        const record *q = &recs[j];
        if (q->scene == r->scene && q->method == r->method && q->precision == 0 && q->n == r->n &&
            q->tau == r->tau && usable(q))
            return q;
    }
    return NULL;
}

/* float against double: the smallest error of each, the runs where rounding dominates, the step time */
static void print_float_double(const record *recs, int n_recs) {
    int sc, m, i;
    printf("\nfloat against double (same flow, method, N, tau):\n");
    for (sc = 0; sc < 2; ++sc)
        for (m = 0; m < N_METHODS; ++m) {
            const record *bf = NULL, *bd = NULL;
            double lo = HUGE_VAL, hi = 0;
            int pairs = 0, dom = 0;
            for (i = 0; i < n_recs; ++i) {
                const record *r = &recs[i], *q;
                if (r->scene != sc || r->method != m || !usable(r)) continue;
                if (r->precision == 1 && (!bf || r->error < bf->error)) bf = r;
                if (r->precision == 0 && (!bd || r->error < bd->error)) bd = r;
                if (r->precision != 1 || !(q = double_twin(recs, n_recs, r))) continue;
                pairs++;
                if (r->error > 2 * q->error) {
                    dom++;
                    if (r->error < lo) lo = r->error;
                    if (r->error > hi) hi = r->error;
                }
            }
            if (!bf || !bd) continue;
            printf("  %-12s %-9s smallest error: double %.2e (N=%d tau=%g), float %.2e (N=%d tau=%g); ",
                   scene_names[sc], method_names[m], bd->error, bd->n, bd->tau, bf->error, bf->n, bf->tau);
            if (dom) printf("float > 2 x double in %d of %d runs (float error %.1e .. %.1e there)\n", dom, pairs, lo, hi);
            else printf("float within 2 x double in all %d runs\n", pairs);
        }
    for (sc = 0; sc < 2; ++sc) { /* speed: double time per step / float time per step of the same run, median */
        double ratios[512];
        int nr = 0;
        for (i = 0; i < n_recs && nr < 512; ++i) {
            const record *r = &recs[i], *q;
            if (r->scene != sc || r->precision != 1 || !usable(r) || r->seconds < 0.01) continue;
            if ((q = double_twin(recs, n_recs, r)) && q->steps > 0 && r->steps > 0)
                ratios[nr++] = (q->seconds / q->steps) / (r->seconds / r->steps);
        }
        if (nr) {
            qsort(ratios, (size_t)nr, sizeof ratios[0], tfs_cmp_double);
            printf("  %-12s a float step takes 1/%.2g of a double step (median over %d runs >= 10 ms)\n",
                   scene_names[sc], ratios[nr / 2], nr);
        }
    }
}

/* ---- the sweep --------------------------------------------------------------------- */

/* the runs of a sweep, in order, as (scene, precision, method, N, tau) */
typedef struct sweep {
    const options *o;
    int sc, pr, m, ni, ti;
} sweep;

static int sweep_first(sweep *w, const options *o, int sc) {
    memset(w, 0, sizeof *w);
    w->o = o; w->sc = sc; w->ni = w->ti = -1;
    return 1;
}

/* the next run of scene w->sc whose precision and method are chosen; 0 at the end */
static int sweep_next(sweep *w) {
    const options *o = w->o;
    int nn = w->sc == 0 ? o->n_np : o->n_ntg;
    if (w->ni < 0) { w->ni = 0; w->ti = -1; }
    for (;;) {
        if (++w->ti >= o->n_taus) { w->ti = 0; ++w->ni; }
        if (w->ni >= nn) { w->ni = 0; ++w->m; }
        if (w->m >= N_METHODS) { w->m = 0; ++w->pr; }
        if (w->pr >= 2) return 0;
        if (sup_list_has(o->precisions, precision_names[w->pr]) && sup_list_has(o->methods, method_names[w->m]) &&
            o->n_taus > 0 && nn > 0)
            return 1;
        w->ti = o->n_taus; /* skip this method and precision at once */
        w->ni = nn;
    }
}

static int sweep_n(const sweep *w) { return w->sc == 0 ? w->o->np[w->ni] : w->o->ntg[w->ni]; }
static double sweep_tau(const sweep *w) { return w->o->taus[w->ti]; }
static int skipped_run(const options *o, int sc, int n, double tau) {
    return o->max_updates > 0 && est_updates(o, sc, n, tau) > o->max_updates;
}

/* The sweep's size before any run: every run's steps countable, the whole at most
   TF_WORK_LIMIT cell updates unless --force; lists the skipped (N, tau). 0, or 2. */
static int plan_sweep(const options *o, double cost[2]) {
    double total = 0;
    int sc, ni, ti;
    for (sc = 0; sc < 2; ++sc) {
        sweep w;
        int first = 1;
        cost[sc] = 0;
        if (!sup_list_has(o->scenes, scene_names[sc])) continue;
        for (sweep_first(&w, o, sc); sweep_next(&w);) {
            int n = sweep_n(&w);
            double tau = sweep_tau(&w), c = est_updates(o, sc, n, tau), steps = est_steps(o, sc, n, tau);
            if (skipped_run(o, sc, n, tau)) continue;
            if (!(steps <= TF_MAX_STEPS)) {
                fprintf(stderr, "tradeoff_fluid: %s with --%s %d and --taus %.15g (--max-t1 %g) means up to %.3g "
                        "steps in one run, more than can be counted (%.0e)\n", scene_names[sc],
                        sc == 0 ? "n-poiseuille" : "n-tg", n, tau, o->max_t1, steps, TF_MAX_STEPS);
                return 2;
            }
            if (!(c <= TF_WORK_LIMIT) && !o->force) {
                fprintf(stderr, "tradeoff_fluid: %s with --%s %d and --taus %.15g needs an estimated %.3g cell "
                        "updates in one run (--max-updates %g), above the limit of %.3g for the whole sweep (--force "
                        "runs it anyway)\n", scene_names[sc], sc == 0 ? "n-poiseuille" : "n-tg", n, tau, c,
                        o->max_updates, TF_WORK_LIMIT);
                return 2;
            }
            cost[sc] += c * (w.pr ? 0.5 : 1) + 1e5;
        }
        total += cost[sc];
        for (ni = 0; ni < (sc == 0 ? o->n_np : o->n_ntg); ++ni) /* the skipped (N, tau): the same for every method */
            for (ti = 0; ti < o->n_taus; ++ti) {
                int n = sc == 0 ? o->np[ni] : o->ntg[ni];
                if (!skipped_run(o, sc, n, o->taus[ti])) continue;
                if (first) fprintf(stderr, "tradeoff_fluid: %s: skipping N/tau (estimated cell updates > --max-updates %g):",
                                   scene_names[sc], o->max_updates);
                fprintf(stderr, " %d/%g (%.0e)", n, o->taus[ti], est_updates(o, sc, n, o->taus[ti]));
                first = 0;
            }
        if (!first) fprintf(stderr, "\n");
    }
    if (!(total <= TF_WORK_LIMIT) && !o->force) {
        fprintf(stderr, "tradeoff_fluid: the sweep (--scenes %s, --methods %s, --precisions %s, --max-updates %g) needs "
                "an estimated %.3g cell updates, above the limit of %.3g (--force runs it anyway)\n", o->scenes,
                o->methods, o->precisions, o->max_updates, total, TF_WORK_LIMIT);
        return 2;
    }
    return 0;
}

/* One run of the sweep into *rec; a failed set-up counts as a failure. Returns failures. */
static int run_one(const options *o, const sweep *w, record *rec, const sup_progress *prog) {
    tf_spec spec;
    tf_result r;
    int st;
    memset(&spec, 0, sizeof spec);
    spec.scene = w->sc; spec.collision = method_coll[w->m]; spec.magic = method_magic[w->m];
    spec.n = sweep_n(w); spec.nx = o->nx; spec.tau = sweep_tau(w);
    spec.re = w->sc == 0 ? o->re_p : o->re_tg;
    spec.steady_tol = o->steady_tol; spec.max_t1 = o->max_t1; spec.tg_neq = !o->tg_eq;
    spec.min_seconds = o->min_seconds; spec.repeats = o->repeats;
    st = w->pr == 0 ? tradeoff_fluid_run_double(&spec, &r) : tradeoff_fluid_run_float(&spec, &r);
    if (st)
        fprintf(stderr, "%stradeoff_fluid: %s %s %s N=%d tau=%g (Ma %.2g): %s\n", prog->tty ? "\n" : "",
                scene_names[w->sc], method_names[w->m], precision_names[w->pr], spec.n, spec.tau, r.mach,
                st == -100 ? "set-up failed" : lbm_status_message(st));
    rec->scene = w->sc; rec->method = w->m; rec->precision = w->pr; rec->n = spec.n; rec->tau = spec.tau;
    rec->dt = (spec.tau - 0.5) / (3.0 * spec.n * spec.n);
    rec->seconds = r.seconds; rec->error = r.error; rec->mach = r.mach; rec->slip = r.slip;
    rec->remaining = r.remaining; rec->status = st; rec->end = r.end; rec->steps = r.steps;
    if (w->sc != TF_POISEUILLE) rec->end = TF_END_STEADY;
    return st == -100;
}

/* Every run of the sweep, each a CSV row when it succeeded. *recs grows; returns failures. */
static int run_sweep(const options *o, const double cost[2], FILE *csv, record **recs, int *n_recs, int *n_rows,
                     int *skipped) {
    int sc, cap = 0, failures = 0;
    for (sc = 0; sc < 2; ++sc) {
        sup_progress prog;
        sweep w;
        double done = 0;
        if (!sup_list_has(o->scenes, scene_names[sc]) || cost[sc] == 0) continue;
        sup_progress_start(&prog, sc == 0 ? "tradeoff_fluid: poiseuille" : "tradeoff_fluid: taylor-green", cost[sc]);
        for (sweep_first(&w, o, sc); sweep_next(&w);) {
            record *rec;
            if (skipped_run(o, sc, sweep_n(&w), sweep_tau(&w))) { ++*skipped; continue; }
            if (*n_recs == cap) {
                record *nr = (record *)realloc(*recs, sizeof **recs * (size_t)(cap = cap ? 2 * cap : 256));
                if (!nr) { fprintf(stderr, "tradeoff_fluid: out of memory\n"); return failures + 1; }
                *recs = nr;
            }
            rec = &(*recs)[(*n_recs)++];
            failures += run_one(o, &w, rec, &prog);
            done += est_updates(o, sc, rec->n, rec->tau) * (w.pr ? 0.5 : 1) + 1e5;
            sup_progress_update(&prog, done);
            if (rec->status == LBM_OK && ++*n_rows)
                fprintf(csv, "%s,%s,%s,%d,%.9g,%.6g,%.6g\n", scene_names[sc], method_names[rec->method],
                        precision_names[rec->precision], rec->n, rec->dt, rec->seconds, rec->error);
            fflush(csv);
        }
        sup_progress_end(&prog);
    }
    return failures;
}

/* ---- options --------------------------------------------------------------------- */

static const int def_np[5] = {8, 16, 32, 64, 128}, def_ntg[5] = {8, 16, 32, 64, 128};
static const double def_taus[5] = {0.51, 0.6, 0.8, 1, 2};

/* The options with their defaults, parsed and checked. 0; 1 after --help (the exit
   code is stdout's); 2 after a message. */
static int parse_options(int argc, char **argv, options *o) {
    static const int quick_np[3] = {8, 16, 32}, quick_ntg[3] = {8, 16, 32};
    static const double quick_taus[3] = {0.6, 1, 2};
    sup_option opts[] = {
        {"--scenes", SUP_OPT_STRING, &o->scenes, NULL, 0, "comma-separated: poiseuille, taylor-green", SUP_RANGE_NONE, 0, 0},
        {"--methods", SUP_OPT_STRING, &o->methods, NULL, 0,
         "comma-separated: bgk, trt (Lambda 1/4, lbm.h's default), trt-3/16 (Lambda 3/16)", SUP_RANGE_NONE, 0, 0},
        {"--precisions", SUP_OPT_STRING, &o->precisions, NULL, 0, "comma-separated: double, float", SUP_RANGE_NONE, 0, 0},
        {"--n-poiseuille", SUP_OPT_INT_LIST, o->np, &o->n_np, MAX_LIST, "channel widths N (fluid rows, cells)",
         SUP_MIN | SUP_MAX, 2, 100000},
        {"--n-tg", SUP_OPT_INT_LIST, o->ntg, &o->n_ntg, MAX_LIST, "Taylor-Green box sides N (cells)", SUP_MIN | SUP_MAX, 4, 20000},
        {"--taus", SUP_OPT_DOUBLE_LIST, o->taus, &o->n_taus, MAX_LIST, "relaxation times (tau+ for TRT; lattice time steps)",
         SUP_MIN_OPEN | SUP_MAX, 0.5, 100},
        {"--re-poiseuille", SUP_OPT_DOUBLE, &o->re_p, NULL, 0, "Reynolds number u_max H / nu (u_max = Re nu / N; dimensionless)",
         SUP_MIN_OPEN | SUP_MAX, 0, 1e6},
        {"--re-tg", SUP_OPT_DOUBLE, &o->re_tg, NULL, 0, "Reynolds number u0 L / nu, L the box side (u0 = Re nu / N; dimensionless)",
         SUP_MIN_OPEN | SUP_MAX, 0, 1e6},
        {"--nx", SUP_OPT_INT, &o->nx, NULL, 0, "Poiseuille: columns of the periodic strip (cells)", SUP_MIN | SUP_MAX, 1, 100000},
        {"--steady-tol", SUP_OPT_DOUBLE, &o->steady_tol, NULL, 0,
         "Poiseuille: steady when the estimated distance to steady < this x u_max", SUP_MIN_OPEN | SUP_MAX, 0, 0.1},
        {"--max-t1", SUP_OPT_DOUBLE, &o->max_t1, NULL, 0, "Poiseuille: stop after this many T1 = N^2/(pi^2 nu) (lattice steps)",
         SUP_MIN | SUP_MAX, 1, 1e4},
        {"--tg-eq", SUP_OPT_FLAG, &o->tg_eq, NULL, 0,
         "Taylor-Green: start from f^eq alone (default: f^eq plus the Chapman-Enskog\n"
         "non-equilibrium part, so the start has the analytic stress)", SUP_RANGE_NONE, 0, 0},
        {"--max-updates", SUP_OPT_DOUBLE, &o->max_updates, NULL, 0,
         "skip runs estimated to take more cell updates than this (0: no limit)", SUP_MIN | SUP_MAX, 0, 1e15},
        {"--min-seconds", SUP_OPT_DOUBLE, &o->min_seconds, NULL, 0, "runs shorter than this (s) are repeated ...",
         SUP_MIN | SUP_MAX, 0, 60},
        {"--repeats", SUP_OPT_INT, &o->repeats, NULL, 0, "... this many times, keeping the median", SUP_MIN | SUP_MAX, 1, 15},
        {"--quick", SUP_OPT_FLAG, &o->quick, NULL, 0, "small sweep (N 8,16,32; tau 0.6,1,2) unless those lists are given",
         SUP_RANGE_NONE, 0, 0},
        {"--force", SUP_OPT_FLAG, &o->force, NULL, 0, "run even when the sweep's estimate is above 2e10 cell updates",
         SUP_RANGE_NONE, 0, 0},
        {"--out", SUP_OPT_STRING, &o->out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
    };
    int st;
    memset(o, 0, sizeof *o);
    o->out = "out"; o->scenes = "poiseuille,taylor-green"; o->precisions = "double,float";
    o->methods = "bgk,trt,trt-3/16";
    memcpy(o->np, def_np, sizeof def_np); o->n_np = 5;
    memcpy(o->ntg, def_ntg, sizeof def_ntg); o->n_ntg = 5;
    memcpy(o->taus, def_taus, sizeof def_taus); o->n_taus = 5;
    o->nx = 4; o->re_p = 10; o->re_tg = 10; o->steady_tol = 1e-7; o->max_t1 = 40; o->max_updates = 3e7;
    o->min_seconds = 0.05; o->repeats = 3;
    st = sup_parse(argc, argv, "tradeoff_fluid",
                   "Speed against accuracy for lbm.h: BGK and TRT, double and float, resolution and tau on\n"
                   "plane Poiseuille flow (to steady state) and the Taylor-Green vortex (to its 1/e time);\n"
                   "wall time against the error from the analytic solution, and Pareto fronts.",
                   opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? 1 : 2;
    if (o->quick) {
        if (sup_same_ints(o->np, o->n_np, def_np, 5)) { memcpy(o->np, quick_np, sizeof quick_np); o->n_np = 3; }
        if (sup_same_ints(o->ntg, o->n_ntg, def_ntg, 5)) { memcpy(o->ntg, quick_ntg, sizeof quick_ntg); o->n_ntg = 3; }
        if (sup_same_doubles(o->taus, o->n_taus, def_taus, 5)) { memcpy(o->taus, quick_taus, sizeof quick_taus); o->n_taus = 3; }
    }
    if (!sup_list_valid("tradeoff_fluid", "scene in --scenes", o->scenes, scene_names, 2) ||
        !sup_list_valid("tradeoff_fluid", "method in --methods", o->methods, method_names, N_METHODS) ||
        !sup_list_valid("tradeoff_fluid", "precision in --precisions", o->precisions, precision_names, 2))
        return 2;
    return 0;
}

/* ---- main ---------------------------------------------------------------------- */

/* Closes f; 1 after a message naming path when anything written to it failed. */
static int close_checked(FILE *f, const char *path) {
    int bad = ferror(f) != 0, e = errno;
    if (fclose(f) != 0) { bad = 1; e = errno; }
    if (bad) fprintf(stderr, "tradeoff_fluid: cannot write %s: %s\n", path, strerror(e));
    return bad;
}

static int stdout_checked(void) {
    if (fflush(stdout) == 0 && !ferror(stdout)) return 0;
    fprintf(stderr, "tradeoff_fluid: cannot write to stdout: %s\n", strerror(errno));
    return 1;
}

int main(int argc, char **argv) {
    options o;
    record *recs = NULL;
    int n_recs = 0, n_rows = 0, failures, skipped = 0, st, sc;
    double cost[2], t_start = sup_now();
    FILE *csv;
    char path[1024];

    if ((st = parse_options(argc, argv, &o)) != 0) return st == 1 ? stdout_checked() : 2;
    if ((st = plan_sweep(&o, cost)) != 0) return st;
    csv = sup_open_out(o.out, "tradeoff_fluid.csv", path, sizeof path);
    if (!csv) return 1;
    /* dt: the lattice step in the scene's units (H or L = 1, nu = 1): (tau - 1/2) / (3 N^2) */
    fprintf(csv, "scene,method,precision,resolution,dt,seconds,error\n");
    printf("tradeoff_fluid: poiseuille Re = u_max H/nu = %g, strip of %d columns, steady to %g; "
           "taylor-green Re = u0 L/nu = %g, to t = 1/(2 nu k^2), start %s\n",
           o.re_p, o.nx, o.steady_tol, o.re_tg, o.tg_eq ? "f^eq" : "f^eq + f^neq");
    failures = run_sweep(&o, cost, csv, &recs, &n_recs, &n_rows, &skipped);
    failures += close_checked(csv, path);

    failures += write_svg(o.out, "tradeoff_fluid.svg",
                          "Plane Poiseuille (Guo force, bounce-back walls) to steady state: error against time",
                          "max |u - u_analytic| / u_max", recs, n_recs, TF_POISEUILLE);
    failures += write_svg(o.out, "tradeoff_fluid_tg.svg",
                          "Taylor-Green vortex to t = 1/(2 nu k^2): error against time",
                          "L2 velocity error / L2 analytic velocity", recs, n_recs, TF_TAYLOR_GREEN);
    for (sc = 0; sc < 2; ++sc) {
        int any = 0, i;
        for (i = 0; i < n_recs; ++i) any |= recs[i].scene == sc;
        if (any) print_matrix(recs, n_recs, sc, sc == 0 ? o.np : o.ntg, sc == 0 ? o.n_np : o.n_ntg, o.taus, o.n_taus);
    }
    print_slip_check(recs, n_recs);
    print_tg_check(recs, n_recs);
    print_targets(recs, n_recs);
    print_targets_by_method(recs, n_recs);
    print_float_double(recs, n_recs);
    printf("tradeoff_fluid: %d rows in %s/tradeoff_fluid.csv, %d runs skipped (--max-updates); %.1f s in all%s\n",
           n_rows, o.out, skipped, sup_now() - t_start, failures ? " (with failures, see stderr)" : "");
    free(recs);
    failures += stdout_checked();
    return failures ? 1 : 0;
}
