/* cd_test_util.h - the coaldiff.h test programs' shared helpers: read-backs that
   give NaN or 0 when refused, a work block for every method, and the periodic
   hexagonal sheet with both outer rows held. Include after coaldiff.h (and dem.h
   for the sheet). */
#ifndef CD_TEST_UTIL_H
#define CD_TEST_UTIL_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The amount held by the non-fixed particles (cd_get_stats; NaN when refused). */
static inline double held_of(const cd_system *s) {
    cd_stats st;
    return cd_get_stats(s, &st) == CD_OK ? st.held : NAN;
}

/* The stability limit (0 when refused). */
static inline double stable_dt(const cd_system *s) {
    double dt = 0;
    return cd_stable_dt(s, &dt) == CD_OK ? dt : 0;
}

/* A work block for every method of s's present counts, enough also for
   released_each (RKL2 needs most with it); freed by the caller. */
static inline void *work_for(cd_system *s) {
    double *each = s->p.released_each, dummy = 0;
    size_t bytes = 0;
    int m;
    if (!each) s->p.released_each = &dummy;
    for (m = CD_EULER; m <= CD_CRANK_NICOLSON; ++m)
        if (cd_work_bytes(s, (cd_method)m) > bytes) bytes = cd_work_bytes(s, (cd_method)m);
    s->p.released_each = each;
    s->work = malloc(bytes ? bytes : 1);
    s->work_bytes = bytes;
    return s->work;
}

#ifdef DEM_H
/* A periodic hexagonal sheet of radius-1 disks: top row held at HEX_SHEET_TOP,
   bottom row at HEX_SHEET_BOTTOM, HEX_SHEET_INSIDE between; measure the cell
   area, uniform conductance g_all; prepared, with a work block for every method. */
#define HEX_SHEET_INSIDE 0.6
#define HEX_SHEET_TOP 0.5
#define HEX_SHEET_BOTTOM 0.2

typedef struct hex_sheet {
    int rows, np, nl, *row, *li, *lj;
    dem_real *x, *y;
    cd_real *c;
    unsigned char *role;
    cd_system s;
} hex_sheet;

static inline void hex_sheet_init(hex_sheet *sh, int rows, int cols, double g_all) {
    dem_hex h = dem_default_hex();
    size_t np, nl;
    int i;
    memset(sh, 0, sizeof *sh);
    h.rows = rows; h.cols = cols; h.radius = 1; h.periodic_x = 1;
    dem_hex_counts(&h, &sh->np, &sh->nl);
    sh->rows = rows;
    np = (size_t)sh->np; nl = (size_t)sh->nl;
    sh->x = (dem_real *)malloc(sizeof(dem_real) * np); sh->y = (dem_real *)malloc(sizeof(dem_real) * np);
    sh->c = (cd_real *)malloc(sizeof(cd_real) * np); sh->row = (int *)malloc(sizeof(int) * np);
    sh->role = (unsigned char *)malloc(np);
    sh->li = (int *)malloc(sizeof(int) * nl); sh->lj = (int *)malloc(sizeof(int) * nl);
    dem_hex_build(&h, sh->x, sh->y, sh->row, sh->np, sh->li, sh->lj, sh->nl);
    for (i = 0; i < sh->np; ++i) {
        int top = sh->row[i] == rows - 1, bottom = sh->row[i] == 0;
        sh->role[i] = top || bottom ? CD_FIXED : CD_FREE;
        sh->c[i] = (cd_real)(top ? HEX_SHEET_TOP : bottom ? HEX_SHEET_BOTTOM : HEX_SHEET_INSIDE);
    }
    sh->s = cd_default_system();
    sh->s.p.n = sh->np; sh->s.p.c = sh->c; sh->s.p.measure_all = dem_hex_cell_area(1); sh->s.p.role = sh->role;
    sh->s.l.n = sh->nl; sh->s.l.i = sh->li; sh->s.l.j = sh->lj; sh->s.l.g_all = g_all;
    work_for(&sh->s);
    cd_prepare(&sh->s);
}

static inline void hex_sheet_free(hex_sheet *sh) {
    free(sh->x); free(sh->y); free(sh->c); free(sh->row); free(sh->role); free(sh->li); free(sh->lj);
    free(sh->s.work);
}
#endif

#endif /* CD_TEST_UTIL_H */
