/* bench_threads.h - what bench_threads.c (built with -fopenmp) and
   bench_threads_serial.c (built without it: the serial build of the same kernels,
   linked into the same program) share: each kernel's context and the serial
   translation unit's calls. The contexts hold the headers' own structs, whose
   layouts do not depend on OpenMP (coaldiff.h's and lbm.h's work blocks neither);
   dem.h's work block does (the threaded force pass keeps its owners there), so each
   build steps its own sample. Needs coaldiff.h, dem.h, lbm.h and bench_sample.h
   included first. */
#ifndef BENCH_THREADS_H
#define BENCH_THREADS_H

typedef struct bt_link {
    cd_system s;
    cd_method m;
    double dt;
    int status;
} bt_link;

typedef struct bt_psm {
    lbm_grid g;
    lbm_disks d;
    lbm_real *x;
    unsigned char *type;
    lbm_real *frac;
    int *owner, status;
    long calls;
} bt_psm;

typedef struct bt_dem {
    bs_sample b;
    double dt, shift;
    long shifted;
    int status;
} bt_dem;

/* The kernels' calls (bench_threads_kernels.h), once per build: bt_ in the OpenMP
   one (bench_threads.c), bts_ in the serial one (bench_threads_serial.c). */
#define BENCH_THREADS__CALLS(p)                                                                       \
    void p##link_step(void *ctx);   /* cd_step(&x->s, x->m, x->dt) */                                 \
    void p##lbm_step(void *ctx);    /* lbm_step(g); a failure sets g->tau = -1 */                      \
    void p##psm_call(void *ctx);    /* the disks moved a little, lbm_psm_map */                        \
    int p##dem_build(bt_dem *d, const bs_spec *sp); /* bs_build, dt = 0.1 dt_crit, shift 0.15 r */     \
    void p##dem_step(void *ctx);    /* dem_step */                                                     \
    void p##dem_rebuild(void *ctx); /* every disk shifted by +-shift, then dem_step (which rebuilds) */
BENCH_THREADS__CALLS(bt_)
BENCH_THREADS__CALLS(bts_)

#endif /* BENCH_THREADS_H */
