/* tradeoff.c - speed against accuracy, measured.

   For the two scenes with an analytic answer, every integrator over a range of
   step sizes and sample resolutions, in double and in float: the wall time of
   the stepping loop against the error, and the Pareto front of each method.

     sheet     the plane sheet of examples/sheet.c with periodic sides (every
               row uniform: exactly 1D), l = rows sqrt(3) r, top row fixed at
               0.5, bottom at 0.2, interior 0.6, D_p = 6, run to the half time.
               error (scene `sheet`): |D_m/D_p - sqrt(3)| / sqrt(3), D_m =
               tau_1/2 l^2 / t_1/2 with tau_1/2 = cd_sheet_half_tau() and t_1/2
               interpolated linearly between the two steps around 1/2.
               error (scene `sheet_loss`, the same runs): the largest
               |M_t/M_inf - cd_sheet_loss(tau, 1e-14)| at the steps taken,
               tau = sqrt(3) D_p t / l^2.
     cylinder  the disc of examples/cylinder.c (cut from the packing around a
               particle, rim fixed at 0, the rest at 1), a = a_cells =
               sqrt(N A / pi), D_p = 6, run to tau = D_m t / a^2 = 0.3.
               error: the largest |M_t/M_inf - cd_cylinder_loss(tau, 1e-12)|
               at the steps taken.

   THE ERROR IS THE WHOLE ERROR, NOT THE TIME ERROR ALONE: it is measured
   against the continuum solution, so it holds the spatial error of the
   particle model (which depends on the resolution: rows or R) as well as the
   integrator's error (which depends on dt). A front therefore combines both:
   refining dt below the spatial error buys nothing, and only a finer sample
   lowers the floor. On the cylinder the spatial error (first order in h/a:
   0.07 at R = 10, 0.02 at R = 40, docs/VALIDATION.md section 5) dominates
   every integrator.
   Two consequences to read the fronts by: errors of opposite sign can cancel
   (the sheet's model error is positive at few rows, backward Euler's and
   large-step RKL2's are negative, so some coarse runs land closer to sqrt(3)
   than finer ones); and the loss errors are taken at the steps a run takes,
   so a run with large steps does not sample the very start of the curve,
   where the model's error is largest (Crank's loss grows like sqrt(tau)):
   on the cylinder that flatters dt >= 10 dt_max a little.

   The time step is dt = m x dt_max, dt_max = cd_stable_dt() = A / (6 D_p) on
   both scenes (0.0962 for D_p = 6; the `dt` column is absolute). Explicit
   Euler cannot go above dt_max (cd_step refuses; cd_advance would sub-cycle,
   which is the same run at more cost), so it takes m = 1 (--dt-euler); RKL2
   picks its stages for each super-step, the implicit methods solve one system
   per step by conjugate gradients (s.cg_tol 1e-12 in double, 1e-6 in float).
   A step of the sheet that lands past the half time is not shortened: the
   half time is interpolated, which is part of the method's error at large dt.

   Float: the concentrations, measures and conductances are float, the budgets
   double (released, and s.rounding, the amount created by rounding the
   concentrations to float, so held + released - rounding = initial). The
   implicit steps' CG cannot reach 1e-12 in float, so float uses 1e-6: part
   of float's speed-up on the implicit methods is that looser solve. The
   budget check printed at the end shows how far each method's budget closes
   (Euler counts s.rounding particle by particle, the implicit steps the
   rounding of their solution to float; RKL2 keeps its stages in float, so
   released takes up their rounding and s.rounding stays 0; the CG residual
   moves the state, not the budget, which books the fall of the amount held).

   Wall time: sup_now() (monotonic) around the stepping loop only (set-up and
   the comparison with Crank are outside it); runs shorter than --min-seconds
   (0.2 s) are repeated and the median of --repeats (3) kept.

   Before the sweep starts the work of every run is estimated (steps to its
   end time, times the passes of a step, times the particles: tr_estimate_of)
   and a total above TR_WORK_LIMIT particle-passes is refused unless --force
   is given; repeats of runs shorter than --min-seconds add at most
   repeats x min-seconds each.

   Outputs (in --out, default out/): tradeoff.csv (one row per run and error:
   scene,method,precision,resolution,dt,seconds,error), tradeoff.svg (sheet,
   D_m error against seconds), tradeoff_sheet_loss.svg, tradeoff_cylinder.svg;
   a table on stdout of the fastest run reaching each error target.
   Run with --help for the options; --quick for a smaller sweep.
*/
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coaldiff.h"
#include "../dem.h"
#include "support/cli.h"
#include "support/fs.h"
#include "support/progress.h"
#include "support/svg.h"

#define TR_RUN_NAME tradeoff_run_double
#include "tradeoff_scene.h"

#define TR_WORK_LIMIT 3e10 /* particle-passes a sweep may start without --force */
#define TR_MAX_STEPS 1e15  /* steps of one run even with --force: t + dt still advances */

#define N_METHODS 4
#define MAX_LIST 32

static const char *const method_names[N_METHODS] = {"euler", "rkl2", "backward-euler", "crank-nicolson"};
static const cd_method method_ids[N_METHODS] = {CD_EULER, CD_RKL2, CD_BACKWARD_EULER, CD_CRANK_NICOLSON};
static const char *const precision_names[2] = {"double", "float"};
enum { E_SHEET = 0, E_SHEET_LOSS = 1, E_CYLINDER = 2, N_ERRORS = 3 };
static const char *const error_scene[N_ERRORS] = {"sheet", "sheet_loss", "cylinder"};

/* one row of the CSV */
typedef struct record {
    int kind;       /* E_* */
    int method;     /* index into method_names */
    int precision;  /* 0 double, 1 float */
    int resolution;
    double dt, dt_mult, seconds, error;
} record;

typedef struct options {
    const char *out, *scenes, *methods, *precisions;
    int rows[MAX_LIST], n_rows, radii[MAX_LIST], n_radii, cols, repeats, quick, force;
    double dt_mult[MAX_LIST], dt_euler[MAX_LIST];
    int n_dt_mult, n_dt_euler;
    double dp, tau_end, min_seconds;
} options;

/* ---- the figure --------------------------------------------------------------- */

/* The palette colour mixed with white: the faint dots of all runs. */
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

/* The front of one method and precision: sorted by time, a run is on it when
   its error is below that of every faster run (none beats it in both). */
static int pareto(const record *recs, int n, int kind, int method, int precision, const record **front) {
    const record **all = malloc(sizeof(*all) * (size_t)(n > 0 ? n : 1));
    int i, m = 0, nf = 0;
    double best = HUGE_VAL;
    if (!all) return 0;
    for (i = 0; i < n; ++i)
        if (recs[i].kind == kind && recs[i].method == method && recs[i].precision == precision && recs[i].error > 0)
            all[m++] = &recs[i];
    qsort(all, (size_t)m, sizeof *all, by_time);
    for (i = 0; i < m; ++i)
        if (all[i]->error < best) { best = all[i]->error; front[nf++] = all[i]; }
    free(all);
    return nf;
}

static int write_svg(const char *dir, const char *name, const char *title, const char *ylabel,
                     const record *recs, int n, int kind) {
    sup_plot p;
    const record **front = malloc(sizeof(*front) * (size_t)(n > 0 ? n : 1));
    double *x = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1)), *y = malloc(sizeof(double) * (size_t)(n > 0 ? n : 1));
    char path[1024], label[64], light[16];
    int m, pr, i, nf, nd, st, any = 0;
    if (!front || !x || !y) { free(front); free(x); free(y); return 1; }
    sup_plot_init(&p, title, "wall time of the run / s", ylabel);
    p.width = 820; p.height = 560;
    p.logx = 1; p.logy = 1;
    /* the faint dots first, so the fronts are drawn over them */
    for (pr = 0; pr < 2; ++pr)
        for (m = 0; m < N_METHODS; ++m) {
            for (i = 0, nd = 0; i < n; ++i)
                if (recs[i].kind == kind && recs[i].method == m && recs[i].precision == pr) {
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
            nf = pareto(recs, n, kind, m, pr, front);
            if (!nf) continue;
            for (i = 0; i < nf; ++i) { x[i] = front[i]->seconds; y[i] = front[i]->error; }
            snprintf(label, sizeof label, "%s, %s", method_names[m], precision_names[pr]);
            st = sup_plot_line(&p, nf, x, y, sup_palette(m), label);
            if (st >= 0) { p.series[st].dash = pr ? SUP_DASHED : SUP_SOLID; p.series[st].width = pr ? 1.6 : 2.0; }
            st = sup_plot_dots(&p, nf, x, y, sup_palette(m), NULL);
            if (st >= 0) p.series[st].radius = pr ? 2.2 : 3.0;
        }
    p.legend = SUP_LEGEND_TOP_RIGHT;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    st = any ? sup_plot_write(&p, path) : 0;
    if (st) fprintf(stderr, "tradeoff: cannot write %s: %s\n", path, strerror(errno ? errno : EIO));
    else if (any) printf("tradeoff: wrote %s\n", path);
    sup_plot_free(&p);
    free(front); free(x); free(y);
    return st ? 1 : 0;
}

/* ---- the table ---------------------------------------------------------------- */

static void describe(const record *r, char *buf, size_t cap) {
    snprintf(buf, cap, "%s %s %s=%d dt=%g dt_max", method_names[r->method], precision_names[r->precision],
             r->kind == E_CYLINDER ? "R" : "rows", r->resolution, r->dt_mult);
}

static void print_table(const record *recs, int n) {
    static const double targets[3] = {1e-2, 1e-3, 1e-4};
    static const char *const what[N_ERRORS] = {"sheet D_m", "sheet loss", "cylinder loss"};
    int t, k, i;
    char buf[128];
    printf("\nfastest run reaching each error target (error includes the model's spatial error):\n");
    printf("%-7s  %-14s  %-46s  %10s  %9s\n", "target", "error", "fastest run (method precision resolution dt)",
           "seconds", "error");
    for (k = 0; k < N_ERRORS; ++k) {
        int seen = 0;
        for (i = 0; i < n; ++i) seen |= recs[i].kind == k;
        if (!seen) continue;
        for (t = 0; t < 3; ++t) {
            const record *best = NULL, *closest = NULL;
            for (i = 0; i < n; ++i) {
                if (recs[i].kind != k) continue;
                if (recs[i].error <= targets[t] && (!best || recs[i].seconds < best->seconds)) best = &recs[i];
                if (!closest || recs[i].error < closest->error) closest = &recs[i];
            }
            if (best) {
                describe(best, buf, sizeof buf);
                printf("%-7.0e  %-14s  %-46s  %10.3g  %9.2e\n", targets[t], what[k], buf, best->seconds, best->error);
            } else {
                describe(closest, buf, sizeof buf);
                printf("%-7.0e  %-14s  not reached; smallest error: %s, %.3g s, %.2e\n", targets[t], what[k], buf,
                       closest->seconds, closest->error);
            }
        }
    }
}

/* ---- options ------------------------------------------------------------------ */

static const int def_rows[4] = {17, 34, 68, 136}, def_radii[3] = {10, 20, 40};
static const double def_mult[5] = {1, 3, 10, 30, 100};
static const char *const scene_names[2] = {"sheet", "cylinder"};

static options default_options(void) {
    options o;
    memset(&o, 0, sizeof o);
    o.out = "out"; o.scenes = "sheet,cylinder"; o.precisions = "double,float";
    o.methods = "euler,rkl2,backward-euler,crank-nicolson";
    memcpy(o.rows, def_rows, sizeof def_rows); o.n_rows = 4;
    memcpy(o.radii, def_radii, sizeof def_radii); o.n_radii = 3;
    memcpy(o.dt_mult, def_mult, sizeof def_mult); o.n_dt_mult = 5;
    o.dt_euler[0] = 1; o.n_dt_euler = 1;
    o.cols = 30; o.dp = 6; o.tau_end = 0.3; o.min_seconds = 0.2; o.repeats = 3;
    return o;
}

/* The table, --quick, and the names in the comma lists. 0, 1 (--help) or -1 (a sentence printed). */
static int parse_options(int argc, char **argv, options *o) {
    static const int quick_rows[2] = {17, 34}, quick_radii[2] = {10, 20};
    static const double quick_mult[3] = {1, 10, 100};
    sup_option opts[] = {
        {"--scenes", SUP_OPT_STRING, &o->scenes, NULL, 0, "comma-separated: sheet, cylinder", SUP_RANGE_NONE, 0, 0},
        {"--methods", SUP_OPT_STRING, &o->methods, NULL, 0, "comma-separated: euler, rkl2, backward-euler, crank-nicolson", SUP_RANGE_NONE, 0, 0},
        {"--precisions", SUP_OPT_STRING, &o->precisions, NULL, 0, "comma-separated: double, float", SUP_RANGE_NONE, 0, 0},
        {"--rows", SUP_OPT_INT_LIST, o->rows, &o->n_rows, MAX_LIST, "sheet resolutions (rows; l = rows sqrt(3) r)", SUP_MIN | SUP_MAX, 3, 100000},
        {"--radii", SUP_OPT_INT_LIST, o->radii, &o->n_radii, MAX_LIST, "cylinder resolutions (radius R in particle radii r)", SUP_MIN | SUP_MAX, 3, 2000},
        {"--dt-mult", SUP_OPT_DOUBLE_LIST, o->dt_mult, &o->n_dt_mult, MAX_LIST, "dt / dt_max for rkl2 and the implicit methods", SUP_MIN | SUP_MAX, 1e-3, 1e6},
        {"--dt-euler", SUP_OPT_DOUBLE_LIST, o->dt_euler, &o->n_dt_euler, MAX_LIST, "dt / dt_max for euler (cd_step refuses a step above dt_max)", SUP_MIN | SUP_MAX, 1e-3, 1},
        {"--cols", SUP_OPT_INT, &o->cols, NULL, 0, "sheet: particles per row (periodic sides)", SUP_MIN | SUP_MAX, 3, 100000},
        {"--dp", SUP_OPT_DOUBLE, &o->dp, NULL, 0, "particle-scale diffusion coefficient D_p (r^2/t)", SUP_MIN | SUP_MAX, 1e-6, 1e6},
        {"--tau-end", SUP_OPT_DOUBLE, &o->tau_end, NULL, 0, "cylinder: compare up to tau = D_m t / a^2 = this", SUP_MIN_OPEN | SUP_MAX, 0, 10},
        {"--min-seconds", SUP_OPT_DOUBLE, &o->min_seconds, NULL, 0, "runs shorter than this (s) are repeated ...", SUP_MIN | SUP_MAX, 0, 60},
        {"--repeats", SUP_OPT_INT, &o->repeats, NULL, 0, "... this many times, keeping the median", SUP_MIN | SUP_MAX, 1, 15},
        {"--quick", SUP_OPT_FLAG, &o->quick, NULL, 0, "small sweep (rows 17,34; radii 10,20; dt-mult 1,10,100)\n"
                                                      "unless those lists are given", SUP_RANGE_NONE, 0, 0},
        {"--force", SUP_OPT_FLAG, &o->force, NULL, 0, "run even when the work estimate is above 3e10 particle-passes (some minutes)", SUP_RANGE_NONE, 0, 0},
        {"--out", SUP_OPT_STRING, &o->out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
    };
    int st = sup_parse(argc, argv, "tradeoff",
                       "Speed against accuracy: every integrator, step size, resolution and precision on the sheet\n"
                       "and the cylinder; wall time against error (with the model's spatial error) and Pareto fronts.\n"
                       "Lengths in particle radii r, time in model time units t.",
                       opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st;
    if (o->quick) {
        if (sup_same_ints(o->rows, o->n_rows, def_rows, 4)) { memcpy(o->rows, quick_rows, sizeof quick_rows); o->n_rows = 2; }
        if (sup_same_ints(o->radii, o->n_radii, def_radii, 3)) { memcpy(o->radii, quick_radii, sizeof quick_radii); o->n_radii = 2; }
        if (sup_same_doubles(o->dt_mult, o->n_dt_mult, def_mult, 5)) { memcpy(o->dt_mult, quick_mult, sizeof quick_mult); o->n_dt_mult = 3; }
    }
    if (!sup_list_valid("tradeoff", "scene", o->scenes, scene_names, 2) ||
        !sup_list_valid("tradeoff", "method", o->methods, method_names, N_METHODS) ||
        !sup_list_valid("tradeoff", "precision", o->precisions, precision_names, 2))
        return -1;
    return 0;
}

/* ---- the sweep ------------------------------------------------------------------ */

typedef struct run_item {
    tr_spec spec;
    int scene, precision, method; /* indices into scene_names, precision_names, method_names */
    tr_estimate est;
} run_item;

typedef struct sweep {
    run_item *runs;
    int n_runs, scene_runs[2];
    double work[2];               /* per scene */
    record *recs;
    int n_recs, cap_recs;
    double worst_budget[2][N_METHODS], worst_rounding[N_METHODS];
} sweep;

/* Every run the options ask for, in the order they run, each with its estimate. */
static int sweep_plan(const options *o, sweep *w) {
    int sc, pr, m, ri, di, cap = 2 * 2 * N_METHODS * MAX_LIST * MAX_LIST;
    memset(w, 0, sizeof *w);
    if (!(w->runs = calloc((size_t)cap, sizeof *w->runs))) return -1;
    for (sc = 0; sc < 2; ++sc)
        for (pr = 0; pr < 2; ++pr)
            for (m = 0; m < N_METHODS; ++m) {
                int nd = m == 0 ? o->n_dt_euler : o->n_dt_mult, nres = sc == 0 ? o->n_rows : o->n_radii;
                if (!sup_list_has(o->scenes, scene_names[sc]) || !sup_list_has(o->precisions, precision_names[pr]) ||
                    !sup_list_has(o->methods, method_names[m]))
                    continue;
                for (ri = 0; ri < nres; ++ri)
                    for (di = 0; di < nd; ++di) {
                        run_item *it = &w->runs[w->n_runs++];
                        memset(&it->spec, 0, sizeof it->spec);
                        it->scene = sc; it->precision = pr; it->method = m;
                        it->spec.scene = sc == 0 ? TR_SHEET : TR_CYLINDER;
                        it->spec.method = (int)method_ids[m];
                        it->spec.resolution = sc == 0 ? o->rows[ri] : o->radii[ri];
                        it->spec.cols = o->cols; it->spec.dp = o->dp;
                        it->spec.dt_mult = m == 0 ? o->dt_euler[di] : o->dt_mult[di];
                        it->spec.tau_end = o->tau_end; it->spec.min_seconds = o->min_seconds;
                        it->spec.repeats = o->repeats;
                        it->est = tr_estimate_of(&it->spec, pr == 1);
                        w->work[sc] += it->est.work;
                        w->scene_runs[sc]++;
                    }
            }
    return 0;
}

/* A run by the options that make it: "cylinder --methods euler --precisions float --radii 40 --dt-euler 1 (...)". */
static const char *run_text(const run_item *it, char *buf, size_t cap) {
    snprintf(buf, cap, "%s --methods %s --precisions %s %s %d %s %g (%.3g particles, %.3g steps of dt = %.3g to "
             "t = %.4g)", scene_names[it->scene], method_names[it->method], precision_names[it->precision],
             it->scene ? "--radii" : "--rows", it->spec.resolution, it->method ? "--dt-mult" : "--dt-euler",
             it->spec.dt_mult, it->est.particles, it->est.steps, it->est.dt, it->est.t_end);
    return buf;
}

/* Refuses (a sentence, 1) a run whose clock would stall, and a sweep that
   would take too long, naming its largest run. */
static int sweep_refused(const options *o, const sweep *w) {
    const run_item *big = NULL;
    char run[300], what[400];
    int i;
    for (i = 0; i < w->n_runs; ++i) {
        if (!(w->runs[i].est.steps <= TR_MAX_STEPS)) {
            fprintf(stderr, "tradeoff: %s: more than %.0e steps, beyond which t + dt stops advancing in double: "
                            "not run, even with --force\n", run_text(&w->runs[i], run, sizeof run), TR_MAX_STEPS);
            return 1;
        }
        if (!big || !(w->runs[i].est.work <= big->est.work)) big = &w->runs[i];
    }
    if (!big) return 0;
    snprintf(what, sizeof what, "the sweep of %d runs, the largest %s", w->n_runs, run_text(big, run, sizeof run));
    return sup_work_refused("tradeoff", what, w->work[0] + w->work[1], TR_WORK_LIMIT, o->force);
}

/* One run's rows (both errors on the sheet) into the records and the CSV. */
static int sweep_record(sweep *w, const run_item *it, const tr_result *r, FILE *csv) {
    int e;
    if (r->budget_error > w->worst_budget[it->precision][it->method]) w->worst_budget[it->precision][it->method] = r->budget_error;
    if (it->precision == 1 && fabs(r->rounding) > w->worst_rounding[it->method])
        w->worst_rounding[it->method] = fabs(r->rounding);
    for (e = 0; e < (it->scene == 0 ? 2 : 1); ++e) {
        record rec;
        if (w->n_recs == w->cap_recs) {
            record *nr;
            int cap = w->cap_recs ? 2 * w->cap_recs : 256;
            if (!(nr = realloc(w->recs, sizeof *w->recs * (size_t)cap))) {
                fprintf(stderr, "tradeoff: out of memory\n");
                return 1;
            }
            w->recs = nr; w->cap_recs = cap;
        }
        rec.kind = it->scene == 0 ? (e == 0 ? E_SHEET : E_SHEET_LOSS) : E_CYLINDER;
        rec.method = it->method; rec.precision = it->precision; rec.resolution = it->spec.resolution;
        rec.dt = r->dt; rec.dt_mult = it->spec.dt_mult; rec.seconds = r->seconds;
        rec.error = rec.kind == E_SHEET ? r->dm_error : r->loss_error;
        w->recs[w->n_recs++] = rec;
        fprintf(csv, "%s,%s,%s,%d,%.9g,%.6g,%.6g\n", error_scene[rec.kind], method_names[it->method],
                precision_names[it->precision], rec.resolution, rec.dt, rec.seconds, rec.error);
    }
    fflush(csv);
    return 0;
}

/* The runs of one scene, with progress in particle-passes. The failures. */
static int sweep_scene(sweep *w, int sc, FILE *csv) {
    sup_progress prog;
    double done = 0;
    int i, failures = 0;
    if (!w->scene_runs[sc]) return 0;
    sup_progress_start(&prog, sc == 0 ? "tradeoff: sheet" : "tradeoff: cylinder", w->work[sc]);
    for (i = 0; i < w->n_runs; ++i) {
        const run_item *it = &w->runs[i];
        tr_result r;
        int st;
        if (it->scene != sc) continue;
        st = it->precision == 0 ? tradeoff_run_double(&it->spec, &r) : tradeoff_run_float(&it->spec, &r);
        sup_progress_update(&prog, done += it->est.work);
        if (st) {
            fprintf(stderr, "\ntradeoff: %s %s %s res=%d dt=%g dt_max: %s\n", scene_names[sc], method_names[it->method],
                    precision_names[it->precision], it->spec.resolution, it->spec.dt_mult,
                    st == TR_ERR_SETUP ? "set-up failed" : st == TR_ERR_STEPS ? "more steps than its curve holds"
                                                                              : cd_status_message(st));
            failures++;
            continue;
        }
        if (sweep_record(w, it, &r, csv)) return failures + 1;
    }
    sup_progress_end(&prog);
    return failures;
}

static int write_outputs(const char *dir, const sweep *w) {
    int m, failures = 0;
    failures += write_svg(dir, "tradeoff.svg", "Sheet (periodic, l = rows sqrt(3) r): D_m error against time, Pareto fronts",
                          "|D_m/D_p - sqrt(3)| / sqrt(3)", w->recs, w->n_recs, E_SHEET);
    failures += write_svg(dir, "tradeoff_sheet_loss.svg", "Sheet: largest fractional-loss difference to t_1/2, Pareto fronts",
                          "max |M_t/M_inf - Crank eq. 6|", w->recs, w->n_recs, E_SHEET_LOSS);
    failures += write_svg(dir, "tradeoff_cylinder.svg",
                          "Cylinder (a = a_cells): largest fractional-loss difference to tau = 0.3, Pareto fronts",
                          "max |M_t/M_inf - Crank eq. 12|", w->recs, w->n_recs, E_CYLINDER);
    print_table(w->recs, w->n_recs);
    printf("\namount budget |held + released - rounding - initial| / initial, worst run of each method "
           "(and, float, the largest |s.rounding| / initial):\n");
    for (m = 0; m < N_METHODS; ++m)
        printf("  %-15s double %.1e   float %.1e   float |s.rounding| %.1e\n", method_names[m], w->worst_budget[0][m],
               w->worst_budget[1][m], w->worst_rounding[m]);
    return failures;
}

/* ---- main ---------------------------------------------------------------------- */

int main(int argc, char **argv) {
    options o = default_options();
    sweep w;
    FILE *csv;
    char path[1024];
    double t_start = sup_now();
    int st, failures = 0;

    if ((st = parse_options(argc, argv, &o)) != 0) return st > 0 ? 0 : 2;
    if (sweep_plan(&o, &w) != 0) { fprintf(stderr, "tradeoff: out of memory\n"); return 1; }
    if (sweep_refused(&o, &w)) { free(w.runs); return 2; }
    if (!(csv = sup_open_out(o.out, "tradeoff.csv", path, sizeof path))) { free(w.runs); return 1; }
    fprintf(csv, "scene,method,precision,resolution,dt,seconds,error\n");
    printf("tradeoff: D_p = %g; sheet: periodic, %d per row, l = rows sqrt(3) r, to the half time; "
           "cylinder: a = a_cells, to tau = %g\n", o.dp, o.cols, o.tau_end);
    failures += sweep_scene(&w, 0, csv);
    failures += sweep_scene(&w, 1, csv);
    if (sup_close_out(csv, path)) failures++;
    failures += write_outputs(o.out, &w);
    printf("tradeoff: %d rows in %s/tradeoff.csv; %.1f s in all%s\n", w.n_recs, o.out, sup_now() - t_start,
           failures ? " (with failures, see stderr)" : "");
    free(w.recs); free(w.runs);
    if (sup_check_stdout("tradeoff")) failures++;
    return failures ? 1 : 0;
}
