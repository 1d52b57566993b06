/* bench_threads_kernels.h - bench_threads' calls of each kernel, compiled once in
   the OpenMP build (bench_threads.c) and once in the serial one
   (bench_threads_serial.c); the including file defines BENCH_THREADS_KERNELS_PREFIX
   (bt_ or bts_) first. No include guard: one inclusion per translation unit. */
#define BTK__CAT2(a, b) a##b
#define BTK__CAT(a, b) BTK__CAT2(a, b)
#define BTK(name) BTK__CAT(BENCH_THREADS_KERNELS_PREFIX, name)

void BTK(link_step)(void *ctx) {
    bt_link *x = (bt_link *)ctx;
    x->status |= cd_step(&x->s, x->m, x->dt);
}

void BTK(lbm_step)(void *ctx) {
    lbm_grid *g = (lbm_grid *)ctx;
    if (lbm_step(g) != LBM_OK) g->tau = -1; /* the next step refuses: seen after the timing */
}

/* the disks moved by about a hundredth of a cell (alternately there and back) */
void BTK(psm_call)(void *ctx) {
    bt_psm *p = (bt_psm *)ctx;
    int q;
    lbm_real dx = (lbm_real)(p->calls++ % 2 ? -0.013 : 0.013);
    for (q = 0; q < p->d.n; ++q) p->x[q] += (lbm_real)((q % 3) - 1) * dx;
    p->status |= lbm_psm_map(&p->g, &p->d, p->type, p->frac, p->owner);
}

int BTK(dem_build)(bt_dem *d, const bs_spec *sp) {
    memset(d, 0, sizeof *d);
    if (bs_build(&d->b, sp)) return -1;
    d->dt = 0.1 * d->b.dt_crit;
    d->shift = 0.15 * sp->radius;
    return 0;
}

void BTK(dem_step)(void *ctx) {
    bt_dem *d = (bt_dem *)ctx;
    d->status |= dem_step(&d->b.s, d->dt);
}

/* every disk moved by shift in x (alternately + and -: the floor and the roof are
   horizontal, so nothing else changes), then a step: it rebuilds the list */
void BTK(dem_rebuild)(void *ctx) {
    bt_dem *d = (bt_dem *)ctx;
    dem_real *x = d->b.s.p.x;
    int i, n = d->b.s.p.n;
#if defined(_OPENMP)
#pragma omp parallel for schedule(static)
#endif
    for (i = 0; i < n; ++i) x[i] += (dem_real)d->shift;
    d->shift = -d->shift;
    d->shifted += 1;
    d->status |= dem_step(&d->b.s, d->dt);
}

#undef BTK
#undef BTK__CAT
#undef BTK__CAT2
