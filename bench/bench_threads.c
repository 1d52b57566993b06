/* bench_threads.c - strong scaling of the threaded kernels from 1 to 2 OpenMP
   threads, each against the memory bandwidth of as many threads measured in the
   same run (bench_util.h's yardstick with one thread and bu_yardstick_threads(2):
   copy and triad, each thread its own share of the arrays).

   THE KERNELS (public calls only; each at about 10^6 items, beyond the last-level cache)
     link_uniform, link_perlink   coaldiff.h's explicit Euler step (cd_step, CD_EULER,
                                  dt = dt_max) on a 1024 x 1024 hexagonal sheet
                                  (1,048,576 disks, periodic x, bottom and top rows
                                  fixed: bench_links.c's sheet), g and measure NULL
                                  or one per link and per particle; Mparticle-steps/s.
                                  Counted bytes: the link-rows layout's
                                  (bench/link_bench_body.h, lbk_bytes):
                                  uniform 3 R n + n, per link 4 R n + n + R L.
     link_rkl2_perlink            cd_step(CD_RKL2, 10 dt_max) (6 stages), per link
     link_implicit_perlink        cd_step(CD_BACKWARD_EULER, 10 dt_max) (conjugate
                                  gradients), per link; these two: no roofline (the
                                  passes per step depend on the stages and iterations)
     lbm_step                     lbm.h's D2Q9 TRT step (lbm_step) on a periodic
                                  2048 x 2048 grid of fluid cells (type NULL), double;
                                  MLUPS; 144 B per update counted (9 reals read, 9
                                  written, in place).
     lbm_psm_map                  lbm_psm_map on a 2048 x 2048 grid (x periodic) under
                                  a hexagonal arrangement of 43,656 disks of radius 4.5
                                  to 6.2 cells (bench_lbm.c's pattern spread over the
                                  grid), moved a little before every call; Mcells/s
                                  (cells of the grid per second); counted bytes: the
                                  three maps written once per cell, type, frac, owner:
                                  1 + R + 4 B per cell.
     dem_step                     dem.h's dem_step (the force pass over bonds, contacts
                                  and walls, and the integration; no list rebuild) on
                                  bench_dem.c's bonded crushing sample scaled to
                                  1518 rows x 670 columns, 1,016,301 disks
                                  (bench_sample.h, bs_spec_esys);
                                  Mparticle-steps/s. Counted bytes, the
                                  serial passes' arrays once each: per disk the nine
                                  state arrays (x, y, theta, vx, vy, omega, fx, fy,
                                  torque) read and written and radius, mass, inertia
                                  read, 21 R; per bond i, j, rest, ai, aj, strength,
                                  broken, 8 + 4 R + 1; per list entry i, j, bond and
                                  ut read and written, 12 + 2 R.
     dem_rebuild                  the list rebuild inside dem_step: every call shifts
                                  every disk by +-0.15 r in x (the sample's relations
                                  and its floor and roof do not change; the skin is
                                  0.2 r, so every step rebuilds), the time of those
                                  steps less dem_step's; Mdisks/s; no roofline (a
                                  binning and a search, not a stream).
   THREE BUILDS OF EACH KERNEL in one program: the serial build (bench_threads_serial.c,
   compiled without -fopenmp and linked in; bench_threads_kernels.h holds the calls
   both builds make), and the OpenMP build on 1 and on 2 threads. They step the same
   state in turn (dem.h: each build its own copy of the sample, whose work block
   differs), so that what the OpenMP build costs on one thread is seen beside what a
   second thread gains.
   WHAT IS TIMED: the wall clock (bu_now) over calls of each kernel, the calls per repeat
   calibrated on the serial build for >= SECONDS; then ROUNDS rounds, each one repeat of
   the serial build, one on 1 thread and one on 2 (omp_set_num_threads), so that load
   from other jobs falls on all three alike; medians. Run with OMP_WAIT_POLICY=passive
   where other jobs share the cores (make bench does): spinning threads lose their
   slices to them.
   LINES
     bench: stream_copy_threads, stream_triad_threads              GB/s (1 thread)
     bench: stream_copy_threads2_threads, stream_triad_threads2_threads  GB/s (2 threads)
     bench: stream_copy_speedup_threads                             x (2-thread copy / 1)
     bench: NAME_serial      UNIT  roofline=PCT% (against the one-thread copy)
     bench: NAME_threads1    UNIT  roofline=PCT% (against the one-thread copy)
     bench: NAME_threads2    UNIT  roofline=PCT% (against the two-thread copy)
     bench: NAME_speedup     x     the 1-thread time / the 2-thread time
     bench: NAME_speedup_serial  x the serial build's time / the 2-thread time
   BUILD AND RUN (from the repository root; make bench does this)
     cc -std=c99 -O2 -I. -c bench/bench_threads_serial.c -o bench_threads_serial.o
     cc -std=c99 -O2 -fopenmp -I. bench/bench_threads.c bench_threads_serial.o -o bench_threads -lm
     OMP_WAIT_POLICY=passive ./bench_threads [--small] [--quick] [--only KERNEL]
       --small: 256 x 256 sheet, 512 x 512 grids, 19,518 disks (a check that it runs)
       --quick: 0.1 s repeats, 3 rounds (instead of 0.25 s, 5)
       --only KERNEL: link, lbm, psm or dem alone
   Built without -fopenmp it says so and prints no figure. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "coaldiff.h"
#include "dem.h"
#include "lbm.h"
#include "bench_sample.h"
#include "bench_threads.h"

#define BT_ROUNDS_MAX 15

#if defined(_OPENMP)
#define BENCH_THREADS_KERNELS_PREFIX bt_
#include "bench_threads_kernels.h"

typedef struct bt_opts {
    double seconds;
    int rounds, small;
    const char *only;
} bt_opts;

static void *bt_alloc(size_t n) {
    void *p = calloc(n ? n : 1, 1);
    if (!p) {
        fprintf(stderr, "bench_threads: out of memory (%zu bytes)\n", n);
        exit(1);
    }
    return p;
}

static void bt_threads(int nt) {
#if defined(_OPENMP)
    omp_set_num_threads(nt);
#else
    (void)nt;
#endif
}

/* seconds per call of the serial build's fs(cs) and of the OpenMP build's f(c) on 1
   and 2 threads (medians), timed in interleaved rounds */
typedef struct bt_times {
    bu_stats serial, one, two;
    long calls;
} bt_times;

static bt_times bt_time(const bt_opts *o, bu_fn fs, void *cs, bu_fn f, void *c) {
    double t[3][BT_ROUNDS_MAX], el = 0, t0;
    long calls = 1, i;
    int r, v;
    bt_times out;
    bt_threads(1);
    fs(cs); /* warm-up: page faults, caches */
    for (;;) {
        t0 = bu_now();
        for (i = 0; i < calls; ++i) fs(cs);
        el = bu_now() - t0;
        if (el >= 0.1 * o->seconds || calls >= (1L << 20)) break;
        calls *= 2;
    }
    calls = (long)ceil(o->seconds / (el / (double)calls));
    if (calls < 1) calls = 1;
    bt_threads(2);
    f(c); /* the OpenMP build's first call, with the second thread */
    for (r = 0; r < o->rounds; ++r)
        for (v = 0; v < 3; ++v) {
            bt_threads(v == 2 ? 2 : 1);
            t0 = bu_now();
            if (v == 0)
                for (i = 0; i < calls; ++i) fs(cs);
            else
                for (i = 0; i < calls; ++i) f(c);
            t[v][r] = (bu_now() - t0) / (double)calls;
        }
    bt_threads(1);
    out.serial = bu_summary(t[0], o->rounds);
    out.one = bu_summary(t[1], o->rounds);
    out.two = bu_summary(t[2], o->rounds);
    out.calls = calls;
    return out;
}

/* A kernel's lines: work items per second in `unit` (items / scale) and rooflines
   from `bytes` per call (< 0: none), then the speed-ups. */
static void bt_lines(const char *name, double ts, double t1, double t2, double items, double scale,
                     const char *unit, double bytes) {
    double gs = bytes / ts * 1e-9, g1 = bytes / t1 * 1e-9, g2 = bytes / t2 * 1e-9;
    if (bytes > 0) printf("# %s: %.4g counted MB per call: %.2f (serial build), %.2f (1 thread) and %.2f GB/s "
                          "(2 threads)\n", name, bytes * 1e-6, gs, g1, g2);
    bu_report(items / ts / scale, unit, bytes > 0 ? bu_roofline(gs) : BU_NO_ROOFLINE, "%s_serial", name);
    bu_report(items / t1 / scale, unit, bytes > 0 ? bu_roofline(g1) : BU_NO_ROOFLINE, "%s_threads1", name);
    bu_report(items / t2 / scale, unit, bytes > 0 ? bu_roofline_threads(g2, 2) : BU_NO_ROOFLINE, "%s_threads2",
              name);
    bu_report(t1 / t2, "x", BU_NO_ROOFLINE, "%s_speedup", name);
    bu_report(ts / t2, "x", BU_NO_ROOFLINE, "%s_speedup_serial", name);
}

static void bt_report(const char *name, const bt_times *t, double items, double scale, const char *unit,
                      double bytes) {
    printf("# %s: %ld calls per repeat; ms per call, medians (fastest..slowest): serial build %.4g (%.4g..%.4g), "
           "1 thread %.4g (%.4g..%.4g), 2 threads %.4g (%.4g..%.4g)\n", name, t->calls, t->serial.median * 1e3,
           t->serial.min * 1e3, t->serial.max * 1e3, t->one.median * 1e3, t->one.min * 1e3, t->one.max * 1e3,
           t->two.median * 1e3, t->two.min * 1e3, t->two.max * 1e3);
    bt_lines(name, t->serial.median, t->one.median, t->two.median, items, scale, unit, bytes);
}

/* ---- coaldiff.h: the link kernel and the integrators ------------------------------ */

static int bt_links(const bt_opts *o) {
    int side = o->small ? 256 : 1024, n = 0, nl = 0, i, k, perlink, st;
    dem_hex h = dem_default_hex();
    dem_real *x, *y;
    int *row, *li, *lj;
    unsigned char *role;
    cd_real *c, *meas, *g;
    void *work;
    size_t wb = 0;
    unsigned seed = 12345u;
    cd_system cnt = cd_default_system();
    h.rows = side; h.cols = side; h.radius = 1; h.periodic_x = 1;
    if (dem_hex_counts(&h, &n, &nl) != DEM_OK) return -1;
    x = bt_alloc(sizeof *x * (size_t)n); y = bt_alloc(sizeof *y * (size_t)n); row = bt_alloc(sizeof *row * (size_t)n);
    li = bt_alloc(sizeof *li * (size_t)nl); lj = bt_alloc(sizeof *lj * (size_t)nl);
    role = bt_alloc((size_t)n); c = bt_alloc(sizeof *c * (size_t)n); meas = bt_alloc(sizeof *meas * (size_t)n);
    g = bt_alloc(sizeof *g * (size_t)nl);
    if (dem_hex_build(&h, x, y, row, n, li, lj, nl) != DEM_OK) return -1;
    cnt.p.n = n; cnt.l.n = nl; cnt.p.released_each = NULL;
    for (k = 0; k < 4; ++k) {
        size_t b = cd_work_bytes(&cnt, (cd_method)k);
        if (b > wb) wb = b;
    }
    work = bt_alloc(wb);
    for (i = 0; i < n; ++i) {
        int bottom = row[i] == 0, top = row[i] == side - 1;
        seed = seed * 1664525u + 1013904223u;
        role[i] = (unsigned char)(bottom || top ? CD_FIXED : CD_FREE);
        c[i] = (cd_real)(bottom ? 0.2 : top ? 0.5 : 0.6);
        meas[i] = (cd_real)((double)dem_hex_cell_area(1) * (0.9 + 0.2 * (double)(seed >> 8) / 16777216.0));
    }
    for (k = 0; k < nl; ++k) {
        seed = seed * 1664525u + 1013904223u;
        g[k] = (cd_real)(6.0 * (0.5 + (double)(seed >> 8) / 16777216.0));
    }
    printf("# link: %d x %d hexagonal sheet, periodic x, %d particles, %d links; sizeof(cd_real) = %zu\n", side, side,
           n, nl, sizeof(cd_real));
    for (k = 0; k < 4; ++k) {
        static const char *names[4] = {"link_uniform", "link_perlink", "link_rkl2_perlink", "link_implicit_perlink"};
        static const cd_method methods[4] = {CD_EULER, CD_EULER, CD_RKL2, CD_BACKWARD_EULER};
        double R = (double)sizeof(cd_real), bytes;
        bt_link L;
        bt_times t;
        cd_stats s0, s1;
        perlink = k > 0;
        memset(&L, 0, sizeof L);
        L.s = cd_default_system();
        L.s.p.n = n; L.s.p.c = c; L.s.p.role = role;
        L.s.p.measure = perlink ? meas : NULL; L.s.p.measure_all = (cd_real)dem_hex_cell_area(1);
        L.s.l.n = nl; L.s.l.i = li; L.s.l.j = lj; L.s.l.g = perlink ? g : NULL; L.s.l.g_all = 6;
        L.s.work = work; L.s.work_bytes = wb;
        L.m = methods[k];
        if ((st = cd_prepare(&L.s)) != CD_OK || (st = cd_get_stats(&L.s, &s0)) != CD_OK) {
            fprintf(stderr, "bench_threads: cd_prepare: %s\n", cd_status_message(st));
            return -1;
        }
        L.dt = (L.m == CD_EULER ? 1 : 10) * L.s.dt_max;
        t = bt_time(o, bts_link_step, &L, bt_link_step, &L);
        if (L.status != CD_OK || cd_get_stats(&L.s, &s1) != CD_OK) {
            fprintf(stderr, "bench_threads: %s: a step failed: %s\n", names[k], cd_status_message(L.status));
            return -1;
        }
        bytes = k == 0 ? 3 * R * n + n : k == 1 ? 4 * R * n + n + R * nl + (R < 8 ? R * n : 0) : -1;
        printf("# %s: %s, dt = %g dt_max; budget drift over the run %.1e (relative)\n", names[k],
               L.m == CD_EULER ? "explicit Euler" : L.m == CD_RKL2 ? "RKL2" : "backward Euler", L.dt / L.s.dt_max,
               (s1.total - s0.total) / s0.total);
        if (L.m == CD_BACKWARD_EULER) printf("# %s: %d conjugate-gradient iterations in the last step\n", names[k],
                                             L.s.last_iterations);
        bt_report(names[k], &t, n, 1e6, "Mparticle-steps/s", bytes);
    }
    free(x); free(y); free(row); free(li); free(lj); free(role); free(c); free(meas); free(g); free(work);
    return 0;
}

/* ---- lbm.h: the step and the PSM map ---------------------------------------------- */

static int bt_lbm(const bt_opts *o) {
    int nx = o->small ? 512 : 2048, ny = nx, x, y, st;
    size_t n = lbm_cells(nx, ny);
    lbm_real *ux = bt_alloc(n * sizeof(lbm_real)), *rho = bt_alloc(n * sizeof(lbm_real));
    lbm_grid g = lbm_default_grid();
    bt_times t;
    g.work_bytes = lbm_work_bytes(nx, ny);
    g.work = bt_alloc(g.work_bytes);
    st = lbm_attach(&g, nx, ny, NULL);
    g.collision = LBM_TRT;
    g.tau = (lbm_real)0.8;
    for (y = 0; y < ny; ++y)
        for (x = 0; x < nx; ++x) {
            ux[(size_t)x + (size_t)nx * (size_t)y] = (lbm_real)(0.05 + 0.01 * sin(6.283185307179586 * y / ny));
            rho[(size_t)x + (size_t)nx * (size_t)y] = 1;
        }
    if (st == LBM_OK) st = lbm_init_equilibrium(&g, rho, ux, NULL);
    free(ux); free(rho);
    if (st != LBM_OK) {
        fprintf(stderr, "bench_threads: lbm set-up: %s\n", lbm_status_message(st));
        return -1;
    }
    printf("# lbm_step: %d x %d periodic, all fluid, TRT tau 0.8, sizeof(lbm_real) = %zu, %.0f B per cell of "
           "work block\n", nx, ny, sizeof(lbm_real), (double)g.work_bytes / (double)n);
    t = bt_time(o, bts_lbm_step, &g, bt_lbm_step, &g);
    if (!(g.tau > 0)) {
        fprintf(stderr, "bench_threads: lbm_step failed\n");
        return -1;
    }
    bt_report("lbm_step", &t, (double)n, 1e6, "MLUPS", 18.0 * sizeof(lbm_real) * (double)n);
    free(g.work);
    return 0;
}

static int bt_psm_map(const bt_opts *o) {
    int nx = o->small ? 512 : 2048, ny = nx, cols = (nx - 4) / 10, rows = (int)((ny - 8) / 9.5), nd = cols * rows, q, st;
    size_t n = lbm_cells(nx, ny);
    lbm_real *y = bt_alloc(sizeof(lbm_real) * (size_t)nd), *r = bt_alloc(sizeof(lbm_real) * (size_t)nd);
    lbm_real *f = bt_alloc(3 * sizeof(lbm_real) * (size_t)nd);
    bt_psm p;
    bt_times t;
    memset(&p, 0, sizeof p);
    p.g = lbm_default_grid();
    p.d = lbm_default_disks();
    p.x = bt_alloc(sizeof(lbm_real) * (size_t)nd);
    p.type = bt_alloc(n);
    p.frac = bt_alloc(n * sizeof(lbm_real));
    p.owner = bt_alloc(n * sizeof(int));
    for (q = 0; q < nd; ++q) { /* bench_lbm.c's arrangement, cols per row */
        int i = q % cols, j = q / cols;
        p.x[q] = (lbm_real)(5 + 10.0 * i + 5.0 * (j % 2));
        y[q] = (lbm_real)(6 + 9.5 * j);
        r[q] = (lbm_real)(4.5 + 1.7 * (double)((q * 7919) % 100) / 100.0);
    }
    p.d.n = nd; p.d.x = p.x; p.d.y = y; p.d.r = r; p.d.fx = f; p.d.fy = f + nd; p.d.torque = f + 2 * nd;
    p.g.work_bytes = lbm_work_bytes(nx, ny);
    p.g.work = bt_alloc(p.g.work_bytes);
    if ((st = lbm_attach(&p.g, nx, ny, p.type)) != LBM_OK) {
        fprintf(stderr, "bench_threads: psm attach: %s\n", lbm_status_message(st));
        return -1;
    }
    printf("# lbm_psm_map: %d x %d grid, x periodic, %d disks of radius 4.5 to 6.2 cells\n", nx, ny, nd);
    t = bt_time(o, bts_psm_call, &p, bt_psm_call, &p);
    if (p.status != LBM_OK) {
        fprintf(stderr, "bench_threads: lbm_psm_map: %s\n", lbm_status_message(p.status));
        return -1;
    }
    bt_report("lbm_psm_map", &t, (double)n, 1e6, "Mcells/s", (1.0 + sizeof(lbm_real) + sizeof(int)) * (double)n);
    free(p.g.work); free(p.x); free(p.type); free(p.frac); free(p.owner); free(y); free(r); free(f);
    return 0;
}

/* ---- dem.h: the force pass and the rebuild ---------------------------------------- */

static int bt_dem_run(const bt_opts *o) {
    int rows = o->small ? 211 : 1518, cols = o->small ? 93 : 670;
    bs_spec sp = bs_spec_esys(rows, cols);
    double R = (double)sizeof(dem_real), t_b = bu_now(), bytes, rs, r1, r2;
    long k0, k1, ks0, ks1;
    static bt_dem d, ds; /* the OpenMP build's sample and the serial build's */
    bt_times ts, tr;
    if (bt_dem_build(&d, &sp) || bts_dem_build(&ds, &sp)) return -1;
    printf("# dem: %d x %d bonded sample, %d disks, %d bonds, %d list entries, set-up (both builds) %.1f s, "
           "dt = 0.1 dt_crit\n", rows, cols, d.b.n, d.b.nb, d.b.s.c.n, bu_now() - t_b);
    k0 = d.b.s.rebuilds; ks0 = ds.b.s.rebuilds;
    ts = bt_time(o, bts_dem_step, &ds, bt_dem_step, &d);
    k1 = d.b.s.rebuilds; ks1 = ds.b.s.rebuilds;
    printf("# dem_step: %ld and %ld rebuilds in its calls (0 expected)\n", k1 - k0, ks1 - ks0);
    tr = bt_time(o, bts_dem_rebuild, &ds, bt_dem_rebuild, &d);
    printf("# dem_rebuild: %ld rebuilds in %ld shifted steps, %ld in %ld (serial build; one each expected); %ld "
           "per repeat\n", d.b.s.rebuilds - k1, d.shifted, ds.b.s.rebuilds - ks1, ds.shifted, tr.calls);
    if (d.status != DEM_OK || ds.status != DEM_OK) {
        fprintf(stderr, "bench_threads: dem_step: %s\n", dem_status_message(d.status ? d.status : ds.status));
        return -1;
    }
    bytes = 21 * R * d.b.n + (8 + 4 * R + 1) * d.b.nb + (12 + 2 * R) * d.b.s.c.n;
    bt_report("dem_step", &ts, d.b.n, 1e6, "Mparticle-steps/s", bytes);
    rs = tr.serial.median - ts.serial.median;
    r1 = tr.one.median - ts.one.median;
    r2 = tr.two.median - ts.two.median;
    printf("# dem_rebuild: a step with a rebuild %.4g ms (serial build), %.4g (1 thread), %.4g (2 threads); the "
           "rebuild alone %.4g, %.4g and %.4g ms\n", tr.serial.median * 1e3, tr.one.median * 1e3,
           tr.two.median * 1e3, rs * 1e3, r1 * 1e3, r2 * 1e3);
    if (rs > 0 && r1 > 0 && r2 > 0) bt_lines("dem_rebuild", rs, r1, r2, d.b.n, 1e6, "Mdisks/s", -1);
    else printf("# dem_rebuild: the rebuild's time is below the timing's noise: no figure\n");
    bs_free(&d.b);
    bs_free(&ds.b);
    return 0;
}

#endif /* _OPENMP */

int main(int argc, char **argv) {
#if defined(_OPENMP)
    bt_opts o;
    int k, rc = 0;
    o.seconds = 0.25; o.rounds = 5; o.small = 0; o.only = NULL;
    for (k = 1; k < argc; ++k) {
        if (!strcmp(argv[k], "--small")) o.small = 1;
        else if (!strcmp(argv[k], "--quick")) { o.seconds = 0.1; o.rounds = 3; }
        else if (!strcmp(argv[k], "--only") && k + 1 < argc) o.only = argv[++k];
        else {
            fprintf(stderr, "usage: %s [--small] [--quick] [--only link|lbm|psm|dem]\n", argv[0]);
            return 2;
        }
    }
    bu_begin("threads");
    {
        const char *wait = getenv("OMP_WAIT_POLICY");
        printf("# threads: OpenMP %d, %d processors, OMP_WAIT_POLICY=%s; wall clock; medians of %d rounds of "
               ">= %.2f s per thread count\n", _OPENMP, omp_get_num_procs(), wait ? wait : "(unset)", o.rounds,
               o.seconds);
        if (!bu_yardstick()->ok || !bu_yardstick_threads(2)->ok) return 1;
        bu_report(bu_yardstick_threads(2)->copy_gbs / bu_yardstick()->copy_gbs, "x", BU_NO_ROOFLINE,
                  "stream_copy_speedup_threads");
        if (!o.only || !strcmp(o.only, "link")) rc |= bt_links(&o);
        if (rc == 0 && (!o.only || !strcmp(o.only, "lbm"))) rc |= bt_lbm(&o);
        if (rc == 0 && (!o.only || !strcmp(o.only, "psm"))) rc |= bt_psm_map(&o);
        if (rc == 0 && (!o.only || !strcmp(o.only, "dem"))) rc |= bt_dem_run(&o);
        bu_end();
        return rc ? 1 : 0;
    }
#else
    (void)argc; (void)argv;
    bu_begin("threads");
    printf("# threads: built without OpenMP (-fopenmp): nothing to scale\n");
    bu_end();
    return 0;
#endif
}
