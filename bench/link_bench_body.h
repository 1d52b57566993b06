/* link_bench_body.h - the link-kernel benchmark, compiled once per real type (see
   bench_links.c for what it measures). The including .c file defines, before it:
     CD_REAL        (or leaves it to coaldiff.h's default, double)
     LB_RUN_NAME    the extern function to define (run_links_double / _float)
     LB_TYPE_NAME   "double" / "float", used in the names of the lines
   No include guard on purpose: one inclusion per translation unit. Public API of
   coaldiff.h and dem.h only. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coaldiff.h"
#include "../dem.h"
#include "bench_util.h"
#include "link_bench.h"

#if !defined(LB_RUN_NAME) || !defined(LB_TYPE_NAME)
#error "define LB_RUN_NAME and LB_TYPE_NAME before including link_bench_body.h"
#endif

#define LBK_DP 6.0 /* D_p, the conductance of every link (uniform) or its mean (per link) */

/* One sheet: a hexagonal packing of radius-1 disks (dem_hex_build), the bottom and top
   rows CD_FIXED at 0.2 and 0.5, the rest CD_FREE at 0.6 (examples/sheet.c's case). */
typedef struct lbk_sheet {
    int rows, cols, periodic;
    const char *suffix; /* of the lines' names */
} lbk_sheet;

typedef struct lbk_problem {
    int n, nl;
    int *li, *lj;
    unsigned char *role;
    cd_real *c, *measure, *g;
    void *work;
    size_t work_bytes;
} lbk_problem;

typedef struct lbk_ctx {
    cd_system s;
    double dt;
    int depth;  /* lbk_advance: sub-steps per call */
    int status; /* or of every step's status: stays CD_OK */
} lbk_ctx;

static double lbk_unit(unsigned *state) { /* uniform in [0, 1) */
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / 16777216.0;
}

static void lbk_free(lbk_problem *p) {
    free(p->li); free(p->lj); free(p->role); free(p->c); free(p->measure); free(p->g); free(p->work);
    memset(p, 0, sizeof *p);
}

static int lbk_build(lbk_problem *p, const lbk_sheet *sh) {
    dem_hex h = dem_default_hex();
    dem_real *x, *y;
    int *row, i, k, st;
    unsigned seed = 12345u;
    memset(p, 0, sizeof *p);
    h.rows = sh->rows; h.cols = sh->cols; h.radius = 1; h.periodic_x = sh->periodic;
    if ((st = dem_hex_counts(&h, &p->n, &p->nl)) != DEM_OK) {
        fprintf(stderr, "dem_hex_counts: %s\n", dem_status_message(st));
        return -1;
    }
    x = malloc(sizeof *x * (size_t)p->n);
    y = malloc(sizeof *y * (size_t)p->n);
    row = malloc(sizeof *row * (size_t)p->n);
    p->li = malloc(sizeof *p->li * (size_t)p->nl);
    p->lj = malloc(sizeof *p->lj * (size_t)p->nl);
    p->role = malloc((size_t)p->n);
    p->c = malloc(sizeof(cd_real) * (size_t)p->n);
    p->measure = malloc(sizeof(cd_real) * (size_t)p->n);
    p->g = malloc(sizeof(cd_real) * (size_t)p->nl);
    {
        cd_system counts = cd_default_system();
        counts.p.n = p->n; counts.l.n = p->nl;
        p->work_bytes = cd_work_bytes(&counts, CD_EULER);
        p->work = malloc(p->work_bytes ? p->work_bytes : 1);
    }
    if (!x || !y || !row || !p->li || !p->lj || !p->role || !p->c || !p->measure || !p->g || !p->work) {
        fprintf(stderr, "out of memory\n");
        free(x); free(y); free(row); lbk_free(p);
        return -1;
    }
    st = dem_hex_build(&h, x, y, row, p->n, p->li, p->lj, p->nl);
    if (st != DEM_OK) {
        fprintf(stderr, "dem_hex_build: %s\n", dem_status_message(st));
        free(x); free(y); free(row); lbk_free(p);
        return -1;
    }
    for (i = 0; i < p->n; ++i) {
        int bottom = row[i] == 0, top = row[i] == sh->rows - 1;
        p->role[i] = (unsigned char)(bottom || top ? CD_FIXED : CD_FREE);
        p->c[i] = (cd_real)(bottom ? 0.2 : top ? 0.5 : 0.6);
        p->measure[i] = (cd_real)((double)dem_hex_cell_area(1) * (0.9 + 0.2 * lbk_unit(&seed)));
    }
    for (k = 0; k < p->nl; ++k) p->g[k] = (cd_real)(LBK_DP * (0.5 + lbk_unit(&seed)));
    memset(p->work, 0, p->work_bytes); /* its pages touched before the timing */
    free(x); free(y); free(row);
    return 0;
}

/* perlink 0: g NULL (g_all = D_p), measure NULL (measure_all = the hexagonal cell's
   area). perlink 1: a conductance per link and a measure per particle. */
static int lbk_system(lbk_problem *p, int perlink, lbk_ctx *x) {
    int st;
    long where = -1;
    memset(x, 0, sizeof *x);
    x->s = cd_default_system();
    x->s.p.n = p->n;
    x->s.p.c = p->c;
    x->s.p.role = p->role;
    x->s.p.measure = perlink ? p->measure : NULL;
    x->s.p.measure_all = (cd_real)dem_hex_cell_area(1);
    x->s.l.n = p->nl;
    x->s.l.i = p->li;
    x->s.l.j = p->lj;
    x->s.l.g = perlink ? p->g : NULL;
    x->s.l.g_all = (cd_real)LBK_DP;
    x->s.work = p->work;
    x->s.work_bytes = p->work_bytes;
    st = cd_check(&x->s, &where);
    if (st == CD_OK) st = cd_prepare(&x->s);
    if (st != CD_OK) {
        fprintf(stderr, "coaldiff set-up failed at %ld: %s\n", where, cd_status_message(st));
        return -1;
    }
    x->dt = x->s.dt_max;
    return 0;
}

static void lbk_step(void *ctx) {
    lbk_ctx *x = (lbk_ctx *)ctx;
    x->status |= cd_step(&x->s, CD_EULER, x->dt);
}
/* depth sub-steps of dt_max in one cd_advance: one deep pass (CD_EULER_DEPTH) */
static void lbk_advance(void *ctx) {
    lbk_ctx *x = (lbk_ctx *)ctx;
    x->status |= cd_advance(&x->s, CD_EULER, x->depth * x->dt);
}

/* The bytes one Euler step must move in each layout (R = sizeof(cd_real), n particles,
   L links), each array once per pass that reads or writes it (no write-allocate):
   INDEX PAIRS (int i[L], j[L]: the link list, as cd__link_amounts reads it)
     clear the amounts       R n                                  (write)
     link pass               8 L (i, j) [+ R L g] + R n (gather c) + 2 R n (amounts r+w)
     particle pass           n (role) + 2 R n (amounts read, old c kept there)
                             + 2 R n (c r+w) [+ R n measure]
     uniform 8 R n + n + 8 L;  per link 9 R n + n + (8 + R) L.
   LINK ROWS (what cd_prepare builds and cd_step's Euler step reads: runs of particles
   sharing their offsets j - i, each particle's links in link order; one pass, in place)
     c read (copied ahead into w) R n, w written R n (its reads are of lines just
     written), c written R n, role n [+ the conductances R L (each link's g stored
     once, in the planes cd_prepare lays out on these lattices, and read from memory
     once: its second read, band particles later, is from the cache) + 1/measure R n;
     float builds also read measure for the rounding gain, + R n]; the runs themselves
     (offsets, grouping) are O(runs), 204 on the 68 x 3000 sheet, not counted
     uniform 3 R n + n;  per link 4 R n + n + R L (+ R n in float). */
/* DEEP PASS (cd_advance, k sub-steps per pass, rows as above): the same arrays once per
   pass, so per sub-step the bytes above / k (the rings of the sub-steps between, a few
   band particles each, stay in the cache and are not counted). */
static double lbk_bytes_pairs(const lbk_problem *p, int perlink) {
    double R = (double)sizeof(cd_real), n = p->n, L = p->nl;
    return 8 * R * n + n + 8 * L + (perlink ? R * n + R * L : 0);
}
static double lbk_bytes(const lbk_problem *p, int perlink) {
    double R = (double)sizeof(cd_real), n = p->n, L = p->nl;
    return 3 * R * n + n + (perlink ? R * n + R * L + (R < 8 ? R * n : 0) : 0);
}

/* The arrays the step touches in the rows layout: c, the old c, role [, the
   conductances, 1/measure]. */
static double lbk_working_set(const lbk_problem *p, int perlink) {
    double R = (double)sizeof(cd_real), n = p->n, L = p->nl;
    return 2 * R * n + n + (perlink ? R * n + R * L : 0);
}

/* cd_advance over CD_EULER_DEPTH sub-steps of dt_max per call (one deep pass on one
   thread), on the state the one-step timing left: NAME = link_advance<k>_... */
static int lbk_config_deep(const lb_opts *o, lbk_problem *p, const lbk_sheet *sh, int perlink, lbk_ctx *x) {
    bu_stats t;
    int k = CD_EULER_DEPTH;
    double bytes = lbk_bytes(p, perlink), gbs;
    const char *cfg = perlink ? "perlink" : "uniform", *ty = LB_TYPE_NAME;
    x->depth = k;
    t = bu_time(lbk_advance, x, o->seconds, o->repeats);
    if (x->status != CD_OK || x->s.last_iterations != k) {
        fprintf(stderr, "cd_advance failed: %s\n", cd_status_message(x->status));
        return -1;
    }
    gbs = bytes / t.median * 1e-9; /* the arrays once per pass */
    printf("# link_advance%d_%s_%s%s: %.4g ms per call of %d sub-steps, median of %d (%.4g..%.4g); %.2f counted B "
           "per link-update (the one-step figure / %d)\n", k, cfg, ty, sh->suffix, t.median * 1e3, k, t.n,
           t.min * 1e3, t.max * 1e3, bytes / p->nl / k, k);
    bu_report((double)p->n * k / t.median * 1e-6, "Mparticle-steps/s", BU_NO_ROOFLINE, "link_advance%d_%s_%s%s_psteps",
              k, cfg, ty, sh->suffix);
    bu_report(gbs, "GB/s", bu_roofline(gbs), "link_advance%d_%s_%s%s_bw", k, cfg, ty, sh->suffix);
    bu_report(bytes / p->nl / k, "B/link", BU_NO_ROOFLINE, "link_advance%d_%s_%s%s_bytes", k, cfg, ty, sh->suffix);
    return 0;
}

static int lbk_config(const lb_opts *o, lbk_problem *p, const lbk_sheet *sh, int perlink) {
    lbk_ctx x;
    cd_stats s0, s1;
    bu_stats t;
    double bytes = lbk_bytes(p, perlink), gbs, ws = lbk_working_set(p, perlink);
    const char *cfg = perlink ? "perlink" : "uniform", *ty = LB_TYPE_NAME;
    const bu_bandwidth *bw = bu_yardstick();
    if (lbk_system(p, perlink, &x)) return -1;
    if (cd_get_stats(&x.s, &s0) != CD_OK) return -1;
    t = bu_time(lbk_step, &x, o->seconds, o->repeats);
    if (x.status != CD_OK || cd_get_stats(&x.s, &s1) != CD_OK) {
        fprintf(stderr, "a step failed: %s\n", cd_status_message(x.status));
        return -1;
    }
    gbs = bytes / t.median * 1e-9;
    printf("# link_euler_%s_%s%s: %.4g ms per step, median of %d (%.4g..%.4g), %.3g ns per link; dt = dt_max = "
           "%.4g; %.1f counted B per link-update; working set %.2f MiB against a %.0f MiB last-level cache; "
           "budget (total_end - total_start)/total_start = %.1e\n",
           cfg, ty, sh->suffix, t.median * 1e3, t.n, t.min * 1e3, t.max * 1e3, t.median / p->nl * 1e9, x.dt,
           bytes / p->nl, ws / 1048576.0, (double)bw->llc_bytes / 1048576.0, (s1.total - s0.total) / s0.total);
    bu_report(p->nl / t.median * 1e-9, "Glinks/s", BU_NO_ROOFLINE, "link_euler_%s_%s%s", cfg, ty, sh->suffix);
    bu_report(p->n / t.median * 1e-6, "Mparticle-steps/s", BU_NO_ROOFLINE, "link_euler_%s_%s%s_psteps", cfg, ty,
              sh->suffix);
    bu_report(gbs, "GB/s", bu_roofline(gbs), "link_euler_%s_%s%s_bw", cfg, ty, sh->suffix);
    bu_report(bytes / p->nl, "B/link", BU_NO_ROOFLINE, "link_euler_%s_%s%s_bytes", cfg, ty, sh->suffix);
    printf("# link_euler_%s_%s%s: index pairs would count %.1f B per link-update: %.1f GB/s at this speed, "
           "roofline=%.0f%%\n", cfg, ty, sh->suffix, lbk_bytes_pairs(p, perlink) / p->nl,
           lbk_bytes_pairs(p, perlink) / t.median * 1e-9, bu_roofline(lbk_bytes_pairs(p, perlink) / t.median * 1e-9));
    return lbk_config_deep(o, p, sh, perlink, &x);
}

int LB_RUN_NAME(const lb_opts *o) {
    static const lbk_sheet sheets[4] = {
        {68, 30, 0, "_N2006"},   /* the paper's sample, sealed sides: fits in L2 */
        {68, 3000, 1, "_N204000"}, /* periodic x: LIGGGHTS' comparison, about the size of L3 */
        {1024, 1024, 1, ""},     /* periodic x, 1,048,576 disks: beyond the last-level cache */
        {3000, 68, 1, "_N204000t"}, /* the same count in rows of 68 (band 135): --only N204000t */
    };
    int k, perlink;
    for (k = 0; k < 4; ++k) {
        lbk_problem p;
        if (k == 2 && !o->big) continue;
        if (k == 3 && !o->only) continue;
        if (o->only && strcmp(o->only, sheets[k].suffix[0] ? sheets[k].suffix + 1 : "1024x1024") != 0) continue;
        if (lbk_build(&p, &sheets[k])) return -1;
        printf("# %s%s: %d x %d hexagonal sheet, %s x, %d particles, %d links (%.3f per particle), "
               "sizeof(cd_real) = %zu\n", LB_TYPE_NAME, sheets[k].suffix[0] ? sheets[k].suffix : " (1024 x 1024)",
               sheets[k].rows, sheets[k].cols, sheets[k].periodic ? "periodic" : "sealed", p.n, p.nl,
               (double)p.nl / p.n, sizeof(cd_real));
        for (perlink = 0; perlink <= 1; ++perlink)
            if (lbk_config(o, &p, &sheets[k], perlink)) {
                lbk_free(&p);
                return -1;
            }
        lbk_free(&p);
    }
    fflush(stdout);
    return 0;
}
