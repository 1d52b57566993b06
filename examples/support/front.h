/* front.h - speed-against-accuracy figures: every run as a faint dot, and the Pareto
 * front of each method and precision drawn over them.
 *
 * Part of the coaldiff example support code (tradeoff, tradeoff_fluid). Needs svg.h.
 *
 *   sup_trade_run                        one run: wall time, error, method, precision
 *   int sup_trade_fronts(p, runs, n, method_names, n_methods, precision_names)
 *       adds the series to an initialised plot; the number of runs drawn, or -1 when
 *       memory runs out (the plot then holds what was added so far)
 *   int sup_trade_figure(path, title, ylabel, legend, runs, n, method_names, n_methods,
 *                        precision_names)
 *       the whole figure (820 x 560, log-log, wall time in seconds across) written to
 *       path: 1 written, 0 no run to draw (nothing written), -1 failed (errno set)
 *
 * A run is on its front when its error is below that of every faster run of the same
 * method and precision (no other run beats it in both). Runs with a time or an error
 * that is not positive are left out. Precision 0 is drawn solid, 1 dashed. */
#ifndef SUP_FRONT_H
#define SUP_FRONT_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "svg.h"

typedef struct sup_trade_run {
    double seconds, error;
    int method, precision; /* indices into the caller's name tables; precision 0 or 1 */
} sup_trade_run;

/* the palette colour mixed with white, keeping the fraction keep of it */
static inline void sup_trade_faint_(const char *hex, double keep, char *out, size_t cap) {
    unsigned v = (unsigned)strtoul(hex + 1, NULL, 16);
    int rgb[3], k;
    rgb[0] = (int)(v >> 16 & 255); rgb[1] = (int)(v >> 8 & 255); rgb[2] = (int)(v & 255);
    for (k = 0; k < 3; ++k) rgb[k] = (int)(255 - keep * (255 - rgb[k]) + 0.5);
    snprintf(out, cap, "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
}

static inline int sup_trade_by_time_(const void *a, const void *b) {
    const sup_trade_run *x = *(const sup_trade_run *const *)a, *y = *(const sup_trade_run *const *)b;
    if (x->seconds != y->seconds) return x->seconds < y->seconds ? -1 : 1;
    return x->error < y->error ? -1 : x->error > y->error;
}

static inline int sup_trade_usable_(const sup_trade_run *r) { return r->seconds > 0 && r->error > 0; }

/* the front of one method and precision into front (n entries at most); its length */
static inline int sup_trade_front_(const sup_trade_run *runs, int n, int method, int precision,
                                   const sup_trade_run **all, const sup_trade_run **front) {
    int i, m = 0, nf = 0;
    double best = HUGE_VAL;
    for (i = 0; i < n; ++i)
        if (runs[i].method == method && runs[i].precision == precision && sup_trade_usable_(&runs[i]))
            all[m++] = &runs[i];
    qsort(all, (size_t)m, sizeof *all, sup_trade_by_time_);
    for (i = 0; i < m; ++i)
        if (all[i]->error < best) { best = all[i]->error; front[nf++] = all[i]; }
    return nf;
}

/* the faint dots of every run of one method and precision; how many */
static inline int sup_trade_dots_(sup_plot *p, const sup_trade_run *runs, int n, int method, int precision,
                                  double *x, double *y) {
    char light[16];
    int i, nd = 0, st;
    for (i = 0; i < n; ++i)
        if (runs[i].method == method && runs[i].precision == precision && sup_trade_usable_(&runs[i])) {
            x[nd] = runs[i].seconds; y[nd++] = runs[i].error;
        }
    if (!nd) return 0;
    sup_trade_faint_(sup_palette(method), 0.35, light, sizeof light);
    st = sup_plot_dots(p, nd, x, y, light, NULL);
    if (st >= 0) p->series[st].radius = precision ? 2.0 : 2.6;
    return nd;
}

static inline int sup_trade_fronts(sup_plot *p, const sup_trade_run *runs, int n, const char *const *method_names,
                                   int n_methods, const char *const *precision_names) {
    size_t cap = (size_t)(n > 0 ? n : 1);
    const sup_trade_run **all = (const sup_trade_run **)malloc(sizeof(*all) * cap);
    const sup_trade_run **front = (const sup_trade_run **)malloc(sizeof(*front) * cap);
    double *x = (double *)malloc(sizeof(double) * cap), *y = (double *)malloc(sizeof(double) * cap);
    char label[64];
    int m, pr, i, nf, st, drawn = -1;
    if (all && front && x && y) {
        drawn = 0;
        /* the faint dots first, so the fronts are drawn over them */
        for (pr = 0; pr < 2; ++pr)
            for (m = 0; m < n_methods; ++m) drawn += sup_trade_dots_(p, runs, n, m, pr, x, y);
        for (pr = 0; pr < 2; ++pr)
            for (m = 0; m < n_methods; ++m) {
                nf = sup_trade_front_(runs, n, m, pr, all, front);
                if (!nf) continue;
                for (i = 0; i < nf; ++i) { x[i] = front[i]->seconds; y[i] = front[i]->error; }
                snprintf(label, sizeof label, "%s, %s", method_names[m], precision_names[pr]);
                st = sup_plot_line(p, nf, x, y, sup_palette(m), label);
                if (st >= 0) { p->series[st].dash = pr ? SUP_DASHED : SUP_SOLID; p->series[st].width = pr ? 1.6 : 2.0; }
                st = sup_plot_dots(p, nf, x, y, sup_palette(m), NULL);
                if (st >= 0) p->series[st].radius = pr ? 2.2 : 3.0;
            }
    }
    free(all); free(front); free(x); free(y);
    return drawn;
}

static inline int sup_trade_figure(const char *path, const char *title, const char *ylabel, int legend,
                                   const sup_trade_run *runs, int n, const char *const *method_names,
                                   int n_methods, const char *const *precision_names) {
    sup_plot p;
    int drawn, st;
    sup_plot_init(&p, title, "wall time of the run / s", ylabel);
    p.width = 820; p.height = 560;
    p.logx = 1; p.logy = 1;
    drawn = sup_trade_fronts(&p, runs, n, method_names, n_methods, precision_names);
    p.legend = legend;
    st = drawn > 0 ? sup_plot_write(&p, path) : drawn;
    sup_plot_free(&p);
    return st ? -1 : drawn > 0;
}

#endif /* SUP_FRONT_H */
