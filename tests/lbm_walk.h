/* lbm_walk.h - lbm_sample and lbm_release (2D) against their neighbourhood walk written
   out here, bit for bit; included by test_lbm.c (double), test_lbm_float.c (float) and
   test_lbm_omp.c (built with -fopenmp: lbm_sample shares the disks among the threads).

   120 random scenes: grids of 4..36 cells a side, periodic on both axes, open on x
   (pressure edges) or open on y, with solid and porous cells, partially covered cells
   from lbm_psm_map, an uneven density stepped once or twice (so both storage layouts),
   1..12 disks (some across an edge or off the grid, some centred on a cell with
   r + reach = 5 or 2.5 so that cells lie exactly on the circle, some on a cell corner,
   one now and then wider than the grid and than 1e6), a random reach. Each excess of
   lbm_sample must equal the weighted mean taken here over the written-out cells in
   their order, and the grid after lbm_release must equal, population by population
   and in g.added, a copy given the written-out source list through lbm_add_mass; and
   lbm_add_mass itself against the sources added one by one to the populations read
   before (coupling_add_list); lbm_sample_keep and lbm_release_kept against lbm_sample and
   lbm_release on the same scenes (coupling_keep). */
#ifndef LBM_WALK_H
#define LBM_WALK_H

/* The walk of COUPLING PARTICLES AND GAS written out: the cells of disk q's box (as
   lbm.h bounds it: floor(X - R) - 1 .. ceil(X + R) + 1 on each axis, clipped to the grid
   on an open axis; on a periodic one the centre wrapped into [0, n) first and the box
   one period at most, each cell's nearest image), rows from the bottom, each from the
   left, every cell tested dx^2 + dy^2 <= R^2 and taken when fluid-like with eps < 1.
   Returns the cells found (cell[], w[]) or the centre cell with weight 1 (0: none). */
typedef struct walk_grid {
    int nx, ny, xp, yp;
    const unsigned char *type;
    const lbm_real *frac;
} walk_grid;
static double walk_wrap(double x, int n) {
    double r = x - n * floor(x / n);
    return x >= 0 && x < n ? x : r < n ? r : 0;
}
static int walk_range(double x, double r, int n, int per, int *lo, int *hi) {
    double a = floor(x - r) - 1, b = ceil(x + r) + 1;
    if (per && !(b - a + 1 <= n)) {
        a = ceil(x - 0.5 * n);
        b = a + n - 1;
    }
    if (!per) {
        a = a < 0 ? 0 : a;
        b = b > n - 1 ? n - 1 : b;
    }
    *lo = (int)a;
    *hi = (int)b;
    return a <= b;
}
static int walk_fluid(const walk_grid *wg, size_t c) {
    int t = wg->type[c];
    return t == LBM_FLUID || t == LBM_POROUS || t == LBM_PARTIAL;
}
static size_t walk_cells(const walk_grid *wg, double X, double Y, double R, long *cell, double *w) {
    int i0, i1, j0, j1, i, j;
    size_t m = 0;
    double fi, fj;
    if (wg->xp) X = walk_wrap(X, wg->nx);
    if (wg->yp) Y = walk_wrap(Y, wg->ny);
    if (walk_range(X, R, wg->nx, wg->xp, &i0, &i1) && walk_range(Y, R, wg->ny, wg->yp, &j0, &j1))
        for (j = j0; j <= j1; ++j)
            for (i = i0; i <= i1; ++i) {
                double dx = i - X, dy = j - Y, e;
                size_t c = (size_t)((i + wg->nx) % wg->nx) + (size_t)wg->nx * (size_t)((j + wg->ny) % wg->ny);
                if (!(dx * dx + dy * dy <= R * R) || !walk_fluid(wg, c)) continue;
                e = wg->type[c] == LBM_PARTIAL ? (double)wg->frac[c] : 0;
                if (!(e < 1)) continue;
                cell[m] = (long)c;
                w[m++] = 1 - e;
            }
    if (m > 0) return m;
    fi = floor(X + 0.5);
    fj = floor(Y + 0.5);
    if (wg->xp && fi >= wg->nx) fi = 0;
    if (wg->yp && fj >= wg->ny) fj = 0;
    if (!(fi >= 0 && fi < wg->nx && fj >= 0 && fj < wg->ny)) return 0;
    cell[0] = (long)fi + (long)wg->nx * (long)fj;
    w[0] = 1;
    return walk_fluid(wg, (size_t)cell[0]) ? 1 : 0;
}

/* One random scene of coupling_walk, built the same way every time for a seed: its
   grid (open or periodic axes, solid and porous cells, partially covered cells from
   lbm_psm_map, an uneven gas stepped 1 or 2 times, so either storage layout), the
   disks (some across an edge, some with cells exactly at r + reach, one wider than the
   grid). */
typedef struct walk_scene {
    lbm_grid g;
    unsigned char *type;
    int n, nm;
    lbm_real X[12], Y[12], R[12], fx[12], fy[12], tq[12], amount[12], reach, *frac;
    int *owner;
    lbm_disks d, dm;
} walk_scene;
static void walk_make(walk_scene *s, unsigned seed) {
    unsigned rs = seed;
    int nx, ny, q, k, open;
    size_t n, c;
    lbm_real *rho;
#define WK_RND() (rs = rs * 1103515245u + 12345u, (rs >> 16) & 0x7fffu)
#define WK_U() ((double)WK_RND() / 32768.0)
    nx = 4 + (int)(WK_RND() % 33);
    ny = 4 + (int)(WK_RND() % 33);
    n = (size_t)nx * (size_t)ny;
    open = (int)(seed % 3u);
    s->type = (unsigned char *)calloc(n, 1);
    s->g = lbm_default_grid();
    s->g.work_bytes = lbm_work_bytes(nx, ny);
    s->g.work = calloc(s->g.work_bytes, 1);
    if (open == 1) {
        s->g.left.kind = s->g.right.kind = LBM_EDGE_PRESSURE;
        s->g.left.rho = (lbm_real)1.001;
        s->g.right.rho = 1;
    } else if (open == 2) {
        s->g.bottom.kind = LBM_EDGE_PRESSURE;
        s->g.top.kind = LBM_EDGE_OUTFLOW;
        s->g.bottom.rho = (lbm_real)1.001;
    }
    for (c = 0; c < n; ++c) {
        unsigned r = WK_RND() % 100u;
        s->type[c] = (unsigned char)(r < 12 ? LBM_SOLID : r < 16 ? LBM_POROUS : LBM_FLUID);
    }
    lbm_attach(&s->g, nx, ny, s->type);
    s->g.sigma_all = (lbm_real)0.1;
    s->n = 1 + (int)(WK_RND() % 12);
    s->nm = 1 + (int)(WK_RND() % (unsigned)s->n); /* disks 0..nm-1 are mapped (partial cells) */
    s->reach = (lbm_real)(WK_RND() % 4 == 0 ? 0 : WK_RND() % 3 == 0 ? 1 : 0.5 + 2 * WK_U());
    for (q = 0; q < s->n; ++q) {
        k = (int)(WK_RND() % 4);
        s->X[q] = (lbm_real)(-2 + (nx + 4) * WK_U());
        s->Y[q] = (lbm_real)(-2 + (ny + 4) * WK_U());
        s->R[q] = (lbm_real)(4 * WK_U());
        if (k == 0) { /* on a cell centre, cells exactly at distance r + reach = 5 or 2.5 */
            s->X[q] = (lbm_real)floor(s->X[q]);
            s->Y[q] = (lbm_real)floor(s->Y[q]);
            s->R[q] = (lbm_real)((WK_RND() % 2 ? 5 : 2.5) - (double)s->reach);
            if (s->R[q] < 0) s->R[q] = 0;
        } else if (k == 1) { /* on a cell corner */
            s->X[q] = (lbm_real)(floor(s->X[q]) + 0.5);
            s->Y[q] = (lbm_real)(floor(s->Y[q]) + 0.5);
        }
        s->amount[q] = (lbm_real)(WK_RND() % 5 == 0 ? 0 : 1e-3 * (WK_U() - 0.3));
    }
    if (seed % 7u == 3u) s->R[s->n - 1] = (lbm_real)3e6; /* wider than the grid (and than 1e6) */
    s->frac = (lbm_real *)calloc(n, sizeof(lbm_real));
    s->owner = (int *)calloc(n, sizeof(int));
    s->dm = lbm_default_disks();
    s->dm.n = s->nm;
    s->dm.x = s->X; s->dm.y = s->Y; s->dm.r = s->R; s->dm.fx = s->fx; s->dm.fy = s->fy; s->dm.torque = s->tq;
    s->d = s->dm;
    s->d.n = s->n;
    lbm_psm_map(&s->g, &s->dm, s->type, s->frac, s->owner);
    rho = (lbm_real *)malloc(n * sizeof(lbm_real));
    for (c = 0; c < n; ++c) rho[c] = (lbm_real)(1 + 0.01 * WK_U());
    lbm_init_equilibrium(&s->g, rho, NULL, NULL);
    free(rho);
    for (k = 0; k < 1 + (int)(seed % 2u); ++k) lbm_step(&s->g);
#undef WK_U
#undef WK_RND
}
/* two grids of the same size hold the same populations, bit for bit, and the same g.added */
static int walk_same_gas(const lbm_grid *a, const lbm_grid *b) {
    size_t c, nc = lbm_cells(a->nx, a->ny);
    if (a->added != b->added) return 0;
    for (c = 0; c < nc; ++c) {
        lbm_real fa[9], fb[9];
        lbm_populations(a, (long)c, fa);
        lbm_populations(b, (long)c, fb);
        if (memcmp(fa, fb, sizeof fa) != 0) return 0;
    }
    return 1;
}
static void walk_free(walk_scene *s) {
    free(s->frac);
    free(s->owner);
    free(s->g.work);
    free(s->type);
}

/* lbm_sample and lbm_release against the walk written out above, on 120 random scenes
   (open and periodic axes, both storage layouts): every excess and, after the release,
   every population and g.added equal to the last bit to the same sums taken over the
   written-out cells in their order (lbm_add_mass with the written-out source list). */
static void coupling_walk(void) {
    unsigned seed;
    int bad_sample = 0, bad_release = 0, scenes = 0, q;
    long cells = 0;
    for (seed = 1; seed <= 120; ++seed) {
        walk_scene a, b;
        walk_grid wg;
        lbm_real ex[12];
        long *cell, *rcell, *wcell;
        lbm_real *dm, *rdm;
        double *w;
        size_t cap, m = 0, k, nc;
        int st, st2;
        walk_make(&a, seed);
        walk_make(&b, seed);
        nc = lbm_cells(a.g.nx, a.g.ny);
        wg.nx = a.g.nx;
        wg.ny = a.g.ny;
        wg.xp = a.g.left.kind == LBM_EDGE_PERIODIC;
        wg.yp = a.g.bottom.kind == LBM_EDGE_PERIODIC;
        wg.type = a.type;
        wg.frac = a.frac;
        cap = lbm_release_capacity(&a.g, &a.d, a.reach);
        cell = (long *)malloc(cap * sizeof(long));
        rcell = (long *)malloc((cap + nc) * sizeof(long));
        dm = (lbm_real *)malloc(cap * sizeof(lbm_real));
        rdm = (lbm_real *)malloc((cap + nc) * sizeof(lbm_real));
        w = (double *)malloc(nc * sizeof(double));
        wcell = (long *)malloc(nc * sizeof(long));
        /* the sample */
        st = lbm_sample(&a.g, &a.d, a.reach, 1, NULL, ex);
        for (q = 0; q < a.n; ++q) {
            double R = (double)a.R[q] + (double)a.reach, acc = 0, ws = 0, mean;
            size_t mq = walk_cells(&wg, (double)a.X[q], (double)a.Y[q], R, wcell, w);
            for (k = 0; k < mq; ++k) {
                lbm_real f[9];
                double rho = 0;
                int i;
                lbm_populations(&a.g, wcell[k], f);
                for (i = 0; i < 9; ++i) rho += (double)f[i];
                acc += w[k] * (rho - 1.0);
                ws += w[k];
            }
            mean = mq > 0 && ws > 0 ? acc / ws : 0;
            cells += (long)mq;
            if (st != LBM_OK || ex[q] != (lbm_real)mean) {
                if (bad_sample++ < 3)
                    printf("  walk: seed %u disk %d: lbm_sample %s %.17g, written out %.17g\n", seed, q, lbm_status_message(st),
                           (double)ex[q], mean);
            }
            /* the release's source list, disk by disk (no fluid anywhere near: nothing released) */
            if (mq == 0) a.amount[q] = b.amount[q] = 0;
            if (a.amount[q] == 0) continue;
            for (k = 0, ws = 0; k < mq; ++k) ws += w[k];
            for (k = 0; k < mq; ++k) {
                rcell[m + k] = wcell[k];
                rdm[m + k] = (lbm_real)((double)a.amount[q] * w[k] / ws);
            }
            m += mq;
        }
        st = lbm_release(&a.g, &a.d, a.reach, a.amount, cell, dm, cap);
        st2 = lbm_add_mass(&b.g, (int)m, rcell, rdm);
        {
            int same = st == LBM_OK && st2 == LBM_OK && walk_same_gas(&a.g, &b.g);
            if (!same && bad_release++ < 3)
                printf("  walk: seed %u: lbm_release %s / written-out list %s, added %.17g / %.17g\n", seed, lbm_status_message(st),
                       lbm_status_message(st2), a.g.added, b.g.added);
        }
        ++scenes;
        free(cell);
        free(rcell);
        free(dm);
        free(rdm);
        free(w);
        free(wcell);
        walk_free(&a);
        walk_free(&b);
    }
    printf("  walk: %d random scenes, %ld neighbourhood cells: lbm_sample %d disks off, lbm_release %d scenes off\n",
           scenes, cells, bad_sample, bad_release);
    CHECK(bad_sample == 0, "lbm_sample against the written-out walk: %d disks differ", bad_sample);
    CHECK(bad_release == 0, "lbm_release against the written-out walk: %d scenes differ", bad_release);
}

/* lbm_sample_keep and lbm_release_kept against lbm_sample and lbm_release, bit for bit, on
   the scenes of coupling_walk: every excess equal, and after the release every population
   and g.added; between the two calls the record holds (a third of the scenes), a disk moves
   by a quarter cell, a mapped disk moves and the map is taken again (lbm_psm_map: the
   fractions around it change and the record no longer holds), the
   active disks are half of the releasing ones, or the block is not the record (zeroed, or
   NULL); and the refusals of lbm_sample_keep (every disk active: no block, one byte short of
   lbm_hood_bytes, not aligned) write nothing. */
static void coupling_keep(void) {
    unsigned seed;
    int bad_sample = 0, bad_release = 0, bad_refused = 0, scenes = 0, q;
    for (seed = 1; seed <= 120; ++seed) {
        walk_scene a, b;
        lbm_real exa[12], exb[12], exc[12];
        unsigned char active[12];
        long *cell;
        lbm_real *dm;
        double *hood;
        size_t cap, hb;
        int sta, stb, how = (int)(seed % 6u);
        walk_make(&a, seed);
        walk_make(&b, seed);
        cap = lbm_release_capacity(&a.g, &a.d, a.reach);
        hb = lbm_hood_bytes(&b.g, &b.d, b.reach);
        cell = (long *)malloc(cap * sizeof(long));
        dm = (lbm_real *)malloc(cap * sizeof(lbm_real));
        hood = (double *)malloc(hb + sizeof(double));
        for (q = 0; q < a.n; ++q) active[q] = (unsigned char)(how != 3 || q % 2 == 0);
        for (q = 0; q < 12; ++q) exc[q] = exb[q] = (lbm_real)-7;
        /* refusals first: nothing written */
        if (lbm_sample_keep(&b.g, &b.d, b.reach, 1, NULL, exc, NULL, hb) != LBM_ERR_WORK_SIZE ||
            lbm_sample_keep(&b.g, &b.d, b.reach, 1, NULL, exc, hood, hb - 1) != LBM_ERR_WORK_SIZE ||
            lbm_sample_keep(&b.g, &b.d, b.reach, 1, NULL, exc, (unsigned char *)hood + 1, hb) !=
                LBM_ERR_INVALID_ARGUMENT)
            ++bad_refused;
        for (q = 0; q < 12; ++q) bad_refused += exc[q] != (lbm_real)-7;
        sta = lbm_sample(&a.g, &a.d, a.reach, 1, active, exa);
        stb = lbm_sample_keep(&b.g, &b.d, b.reach, 1, active, exb, hood, hb);
        if (sta != stb || memcmp(exa, exb, sizeof(lbm_real) * (size_t)a.n) != 0) ++bad_sample;
        if (how == 1) { /* a disk moves: the record holds for the others */
            a.X[0] = (lbm_real)(a.X[0] + 0.25);
            b.X[0] = (lbm_real)(b.X[0] + 0.25);
        } else if (how == 2) { /* a mapped disk moves, the map taken again: the record holds no more */
            a.X[0] = (lbm_real)(a.X[0] + 0.25);
            b.X[0] = (lbm_real)(b.X[0] + 0.25);
            lbm_psm_map(&a.g, &a.dm, a.type, a.frac, a.owner);
            lbm_psm_map(&b.g, &b.dm, b.type, b.frac, b.owner);
        } else if (how == 4) {
            memset(hood, 0, hb);
        }
        sta = lbm_release(&a.g, &a.d, a.reach, a.amount, cell, dm, cap);
        stb = lbm_release_kept(&b.g, &b.d, b.reach, b.amount, cell, dm, cap, how == 5 ? NULL : hood, hb);
        {
            int same = sta == stb && walk_same_gas(&a.g, &b.g);
            if (!same && bad_release++ < 3)
                printf("  keep: seed %u (case %d): lbm_release %s, lbm_release_kept %s, added %.17g / %.17g\n", seed, how,
                       lbm_status_message(sta), lbm_status_message(stb), a.g.added, b.g.added);
        }
        ++scenes;
        free(cell);
        free(dm);
        free(hood);
        walk_free(&a);
        walk_free(&b);
    }
    printf("  keep: %d random scenes: lbm_sample_keep %d off, lbm_release_kept %d off, refusals %d off\n", scenes,
           bad_sample, bad_release, bad_refused);
    CHECK(bad_sample == 0, "lbm_sample_keep against lbm_sample: %d scenes differ", bad_sample);
    CHECK(bad_release == 0, "lbm_release_kept against lbm_release: %d scenes differ", bad_release);
    CHECK(bad_refused == 0, "lbm_sample_keep's refusals: %d wrote or gave another status", bad_refused);
}

/* lbm_add_mass against the sources added here one by one, on the scenes of
   coupling_walk (both storage layouts, open and periodic axes, solid and porous cells):
   random source lists made of runs along rows (some across a row's end into the next
   row, some naming a cell twice in a row, some single cells anywhere, the grid's first
   and last cells; a third of the amounts equal to the one before, some +0 and -0),
   each cell's nine populations read before (lbm_populations) and the rest equilibrium
   w_i dm of each of its sources added to them in the list's order; every population of
   every cell and g.added must equal that to the last bit. */
static void coupling_add_list(void) {
    unsigned seed;
    int bad = 0, lists = 0;
    long sources = 0;
    for (seed = 1; seed <= 120; ++seed) {
        walk_scene a;
        unsigned rs = seed * 2654435761u;
        size_t nc, c, k, m = 0;
        long cell[400];
        lbm_real dm[400], *want;
        double added;
        int st, same, i;
        walk_make(&a, seed);
        nc = lbm_cells(a.g.nx, a.g.ny);
#define AL_RND() (rs = rs * 1103515245u + 12345u, (rs >> 16) & 0x7fffu)
        while (m < 300) { /* a run of 1..2 nx cells from a random fluid-like cell */
            long c0 = (long)(AL_RND() % (unsigned)nc), len = 1 + (long)(AL_RND() % (unsigned)(2 * a.g.nx)), r;
            if (AL_RND() % 8 == 0) c0 = AL_RND() % 2 ? 0 : (long)nc - 1;
            for (r = 0; r < len && m < 300; ++r) {
                long cc = (c0 + r) % (long)nc;
                if (a.type[cc] != LBM_FLUID && a.type[cc] != LBM_POROUS && a.type[cc] != LBM_PARTIAL) continue;
                unsigned pick = AL_RND() % 12u;
                cell[m] = cc;
                if (pick < 4 && m > 0) dm[m] = dm[m - 1]; /* the previous amount again (a shared weight) */
                else if (pick == 4) dm[m] = (lbm_real)(AL_RND() % 2 ? 0.0 : -0.0);
                else dm[m] = (lbm_real)(1e-3 * ((double)(AL_RND() % 1000) / 1000.0 - 0.4));
                ++m;
                if (AL_RND() % 9 == 0 && m < 300) { /* the same cell again */
                    cell[m] = cc;
                    dm[m++] = (lbm_real)(2e-4 * ((double)(AL_RND() % 1000) / 1000.0));
                }
            }
        }
#undef AL_RND
        want = (lbm_real *)malloc(9 * nc * sizeof(lbm_real));
        for (c = 0; c < nc; ++c) lbm_populations(&a.g, (long)c, want + 9 * c);
        added = a.g.added;
        for (k = 0; k < m; ++k) { /* w_i dm: dm/9 on the axes, dm/36 on the diagonals, the rest at i = 0 */
            lbm_real a1 = dm[k] * (lbm_real)(1.0 / 9.0), a5 = dm[k] * (lbm_real)(1.0 / 36.0), a0 = dm[k] - (4 * a1 + 4 * a5);
            lbm_real *f = want + 9 * (size_t)cell[k];
            f[0] += a0;
            for (i = 1; i <= 4; ++i) f[i] += a1;
            for (i = 5; i <= 8; ++i) f[i] += a5;
            added += (double)a0 + 4.0 * (double)a1 + 4.0 * (double)a5;
        }
        st = lbm_add_mass(&a.g, (int)m, cell, dm);
        same = st == LBM_OK && a.g.added == added;
        for (c = 0; same && c < nc; ++c) {
            lbm_real f[9];
            lbm_populations(&a.g, (long)c, f);
            same = memcmp(f, want + 9 * c, sizeof f) == 0;
        }
        if (!same && bad++ < 3)
            printf("  add list: seed %u: lbm_add_mass %s, cell %ld off, added %.17g / %.17g\n", seed, lbm_status_message(st),
                   (long)c - 1, a.g.added, added);
        ++lists;
        sources += (long)m;
        free(want);
        walk_free(&a);
    }
    printf("  add list: %d source lists, %ld sources: %d off\n", lists, sources, bad);
    CHECK(bad == 0, "lbm_add_mass against the sources added one by one: %d lists differ", bad);
}

#endif
