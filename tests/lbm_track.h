/* lbm_track.h - lbm_psm_update (the partially saturated map recomputed only where disks
   moved) against lbm_psm_map, bit for bit; included by test_lbm.c (double),
   test_lbm_float.c (float) and test_lbm_omp.c (built with -fopenmp: the update runs on
   2 threads, the full map on 1).

   On grids periodic on both axes (141 x 29), open on x (pressure edges, 41 x 29) and
   walled on y (77 x 29), with solid and porous cells, 64 disks (overlapping, radius 0
   and up to 4.5, two larger than half the grid, some whole periods away from the grid,
   some centred on the sub-cell lattice with a radius that puts sub-cell centres exactly
   on their circle), in both psm_area modes: 300 calls (40 with OpenMP), each moving a
   random subset of the disks by a random amount (1e-15 to 3 cells, 1e-2 and 2e-2 among them: about the gaps of single sub-rows; a radius changed
   now and then, a disk sent a whole period away, a step and its exact undo or an undo
   within rounding, so that sub-centres lie on or next to a circle), and now
   and then cells turned solid or back to fluid in both copies between calls. After every call type, frac and owner of the updated copy must
   equal those of a copy mapped in full from scratch, bit for bit; the test also counts
   how many disks the update recomputed (so the skipping path is seen to run) and how
   many of those were short moves (under a cell: only the cells where a sub-centre
   changed sides recomputed), at least an eighth of them. Then the
   refusals: a missing, short or misaligned block, and a call that fails leaves the
   arrays and the block as they were. */
#ifndef LBM_TRACK_H
#define LBM_TRACK_H

#ifdef _OPENMP
#include <omp.h>
#define TK_THREADS(n) omp_set_num_threads(n)
#else
#define TK_THREADS(n) ((void)0)
#endif

#define TK_N 64

static double tk_rand(unsigned long *s) { /* uniform in [0, 1) */
    *s = *s * 6364136223846793005UL + 1442695040888963407UL;
    return (double)((*s >> 11) & ((1UL << 53) - 1)) / 9007199254740992.0;
}

typedef struct tk_grid {
    lbm_grid g;
    unsigned char *type;
    lbm_real *frac;
    int *owner;
} tk_grid;

static int tk_make(tk_grid *t, int nx, int ny, int kind, int area) {
    size_t n = (size_t)nx * (size_t)ny, c;
    t->type = (unsigned char *)calloc(n, 1);
    t->frac = (lbm_real *)calloc(n, sizeof(lbm_real));
    t->owner = (int *)calloc(n, sizeof(int));
    t->g = lbm_default_grid();
    t->g.work_bytes = lbm_work_bytes(nx, ny);
    t->g.work = malloc(t->g.work_bytes);
    if (!t->type || !t->frac || !t->owner || !t->g.work) return 0;
    for (c = 0; c < n; ++c) t->type[c] = LBM_FLUID;
    if (kind == 1) { /* open x edges */
        t->g.left.kind = t->g.right.kind = LBM_EDGE_PRESSURE;
        t->g.left.rho = t->g.right.rho = 1;
    }
    if (kind == 2) { /* walls on y: solid first and last rows, resting walls */
        for (c = 0; c < (size_t)nx; ++c) t->type[c] = t->type[n - 1 - c] = LBM_SOLID;
        t->g.bottom.kind = t->g.top.kind = LBM_EDGE_PRESSURE;
        t->g.bottom.rho = t->g.top.rho = 1;
    }
    for (c = 3; c < n; c += 97) t->type[c] = LBM_SOLID;
    for (c = 11; c < n; c += 131) t->type[c] = LBM_POROUS;
    t->g.sigma_all = (lbm_real)0.1;
    t->g.psm_area = area;
    return lbm_attach(&t->g, nx, ny, t->type) == LBM_OK;
}
static void tk_free(tk_grid *t) {
    free(t->type);
    free(t->frac);
    free(t->owner);
    free(t->g.work);
}
static int tk_same(const tk_grid *a, const tk_grid *b, size_t n) {
    return !memcmp(a->type, b->type, n) && !memcmp(a->frac, b->frac, n * sizeof(lbm_real)) &&
           !memcmp(a->owner, b->owner, n * sizeof(int));
}

/* the disks: random, then the special ones */
static void tk_disks(lbm_real *X, lbm_real *Y, lbm_real *R, int nx, int ny, unsigned long *s) {
    int q;
    for (q = 0; q < TK_N; ++q) {
        X[q] = (lbm_real)(-3 + (nx + 6) * tk_rand(s));
        Y[q] = (lbm_real)(-3 + (ny + 6) * tk_rand(s));
        R[q] = (lbm_real)(0.3 + 3.2 * tk_rand(s));
    }
    R[0] = 0;
    R[1] = (lbm_real)(0.6 * ny); /* larger than half the grid */
    X[2] = (lbm_real)(X[3] + 0.7); Y[2] = Y[3]; /* overlapping */
    X[4] = (lbm_real)(X[4] + 5 * nx); Y[4] = (lbm_real)(Y[4] - 3 * ny); /* periods away */
    X[5] = (lbm_real)-0.2; Y[5] = (lbm_real)(ny - 0.1); R[5] = (lbm_real)2.2; /* across both edges */
    for (q = 6; q < 12; ++q) { /* on the sub-cell lattice, sub-centres on the circle */
        X[q] = (lbm_real)((2 * (int)(16 * tk_rand(s) * nx / 2) + 1) / 16.0);
        Y[q] = (lbm_real)((2 * (int)(16 * tk_rand(s) * ny / 2) + 1) / 16.0);
        R[q] = (lbm_real)(q % 3 == 0 ? 0.625 : q % 3 == 1 ? 1.25 : 2.5); /* (3, 4, 5) / 8, x 2, x 4 */
    }
    R[12] = (lbm_real)4.5;
    R[13] = (lbm_real)(0.55 * nx); /* wider than half the grid (a whole period of x) */
}

/* one random move of a random subset */
static void tk_move(lbm_real *X, lbm_real *Y, lbm_real *R, const lbm_real *X0, const lbm_real *Y0,
                    const lbm_real *R0, int nx, int ny, unsigned long *s) {
    static const double scale[] = {1e-15, 1e-9, 1e-6, 3e-5, 3e-4, 3e-3, 0.01, 0.02, 0.05, 0.6, 3};
    double share = tk_rand(s);
    int q;
    for (q = 0; q < TK_N; ++q) {
        double u = tk_rand(s), a;
        if (u > share) continue;
        a = scale[(int)(11 * tk_rand(s))];
        if (tk_rand(s) < 0.05) { /* back exactly where it began, or within rounding of it (sub-centres on a circle) */
            double e = tk_rand(s) < 0.5 ? 0 : ldexp(2 * tk_rand(s) - 1, -45);
            X[q] = (lbm_real)((double)X0[q] + e);
            Y[q] = (lbm_real)((double)Y0[q] - e);
            continue;
        }
        X[q] = (lbm_real)((double)X[q] + a * (2 * tk_rand(s) - 1));
        Y[q] = (lbm_real)((double)Y[q] + a * (2 * tk_rand(s) - 1));
        if (tk_rand(s) < 0.05) R[q] = (lbm_real)((double)R[q] * (1 + a * (tk_rand(s) - 0.5) / 4));
        if (tk_rand(s) < 0.01) X[q] = (lbm_real)((double)X[q] + (tk_rand(s) < 0.5 ? nx : -nx));
        if (tk_rand(s) < 0.01) Y[q] = (lbm_real)((double)Y[q] + (tk_rand(s) < 0.5 ? ny : -ny));
        /* keep the disks near the grid */
        if (X[q] < -2 * nx || X[q] > 3 * nx) X[q] = X0[q];
        if (Y[q] < -2 * ny || Y[q] > 3 * ny) Y[q] = Y0[q];
        if (!(R[q] >= 0) || R[q] > 1.5 * R0[q] + 1) R[q] = R0[q];
    }
}

/* lbm__psm_clearance's gaps against the distance from the circle to every sub-centre of
   each group's sub-rows, by brute force (hypot): each group's gap at most the least such
   distance (capped at 1/16), the sub-rows just outside the groups 1/16 or more away, the
   clearance at most every gap, gap[3] the group of the least and gap[2] at most every
   other group's. Returns the number of disks that fail. */
static int tk_gaps(const lbm_grid *g, unsigned long *s) {
    int t, bad = 0;
    for (t = 0; t < 400; ++t) {
        double X = 20 + 100 * tk_rand(s), Y = 8 + 13 * tk_rand(s), R = 0.2 + 4.3 * tk_rand(s), gap[LBM__TK_GAPLEN];
        double tc, m, m0, w, worst = 1;
        int k, ok = 1;
        if (t % 5 == 0) { /* centres on the sub-cell lattice: sub-centres on the circle */
            X = (2 * floor(8 * X) + 1) / 16;
            Y = (2 * floor(8 * Y) + 1) / 16;
        }
        tc = lbm__psm_clearance(g, X, Y, R, gap, NULL, NULL);
        m0 = gap[0];
        w = gap[1];
        if (!(w >= 1)) { ++bad; continue; }
        for (k = 0; k < LBM__TK_NGAP; ++k) {
            ok &= tc <= gap[4 + k] && gap[4 + (int)gap[3]] <= gap[4 + k];
            if (k != (int)gap[3]) ok &= gap[2] <= gap[4 + k];
        }
        for (m = m0 - 3; m < m0 + (double)LBM__TK_NGAP * w + 3; ++m) {
            double py = (2 * m + 1) / 16 - Y, n, least = 1.0 / 16;
            for (n = floor(8 * (X - R) - 2); n <= 8 * (X + R) + 2; ++n) {
                double dd = fabs(hypot((2 * n + 1) / 16 - X, py) - R);
                if (dd < least) least = dd;
            }
            k = (int)floor((m - m0) / w);
            if (k >= 0 && k < LBM__TK_NGAP) ok &= gap[4 + k] <= least + 1e-13;
            else if (fabs(py) > R + 0.0625) ok &= least >= 1.0 / 16;
            else ok = 0; /* a sub-row of the disk outside the groups */
            if (least < worst) worst = least;
        }
        ok &= tc <= worst + 1e-13;
        bad += !ok;
    }
    return bad;
}

/* lbm__psm_clearance's list of the sub-centres nearest the circle against every sub-centre
   by brute force (hypot): the list nearest first, each entry's bound at most its distance,
   its side that of the circle where the sub-centre lies 1e-9 or more off it, the bound for
   the rest (far) at most the distance of every sub-centre left out (capped at 1/16),
   and a list shorter than LBM__TK_NNEAR only when nothing else lies below the cap.
   Returns the number of disks that fail. */
static int tk_near(const lbm_grid *g, unsigned long *s) {
    int t, bad = 0;
    for (t = 0; t < 400; ++t) {
        double X = 20 + 100 * tk_rand(s), Y = 8 + 13 * tk_rand(s), R = 0.2 + 4.3 * tk_rand(s), gap[LBM__TK_GAPLEN];
        double m, n, below = 0, far = -1;
        lbm__near_block nb;
        int k = 0, i, ok = 1;
        if (t % 5 == 0) { /* centres on the sub-cell lattice: sub-centres on the circle */
            X = (2 * floor(8 * X) + 1) / 16;
            Y = (2 * floor(8 * Y) + 1) / 16;
        }
        if (t % 7 == 0) R = (2 * floor(8 * R) + 1) / 16 + 0.0625; /* radii through sub-centres */
        lbm__psm_clearance(g, X, Y, R, gap, &nb, &far);
        while (k < LBM__TK_NNEAR && nb.e[k].bound != HUGE_VALF) ++k;
        ok &= far > 0 && far <= 1.0 / 16;
        for (i = k; i < LBM__TK_NNEAR; ++i) ok &= nb.e[i].bound == HUGE_VALF;
        for (i = 0; ok && i < k; ++i) {
            const lbm__near_entry *e = nb.e + i;
            double dd = hypot((2 * (nb.n0 + e->dn) + 1) / 16 - X, (2 * (nb.m0 + e->dm) + 1) / 16 - Y) - R;
            ok &= e->bound <= fabs(dd) + 1e-13 && e->bound <= far && (i == 0 || nb.e[i - 1].bound <= e->bound);
            if (fabs(dd) >= 1e-9) ok &= e->side == (dd < 0 ? -1 : 1);
        }
        for (m = floor(8 * (Y - R) - 2); ok && m <= 8 * (Y + R) + 2; ++m)
            for (n = floor(8 * (X - R) - 2); n <= 8 * (X + R) + 2; ++n) {
                double dd = fabs(hypot((2 * n + 1) / 16 - X, (2 * m + 1) / 16 - Y) - R);
                int listed = 0;
                for (i = 0; i < k; ++i) listed |= nb.n0 + nb.e[i].dn == n && nb.m0 + nb.e[i].dm == m;
                below += dd < 1.0 / 16 - 1e-9;
                if (!listed) ok &= far <= (dd < 1.0 / 16 ? dd : 1.0 / 16) + 1e-13;
            }
        if (k < LBM__TK_NNEAR) ok &= below <= k;
        bad += !ok;
    }
    return bad;
}

/* Disks drifting as in a crushed sample: each call moves every disk by its own small
   velocity (1e-5 to 3e-4 cells, a few by 1e-3), for 600 calls on a grid periodic in y:
   long chains of moves decided by the list (its bounds carried over from move to move
   until a move passes the far bound), every call equal to lbm_psm_map. */
static void test_psm_update_drift(void) {
    enum { NX = 61, NY = 37, N = 40, CALLS = 600 };
    tk_grid a, b;
    lbm_real X[N], Y[N], R[N];
    double vx[N], vy[N];
    lbm_disks d = lbm_default_disks();
    unsigned long s = 777u;
    size_t tb = lbm_psm_track_bytes(NX, NY, N);
    double *blk = (double *)calloc(tb / sizeof(double) + 1, sizeof(double));
    long listed = 0, chained = 0;
    int q, call, same = 1, st = LBM_OK;
    unsigned char *moved, prev[N];
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    if (!blk || !tk_make(&a, NX, NY, 1, LBM_PSM_AREA_SAMPLED) || !tk_make(&b, NX, NY, 1, LBM_PSM_AREA_SAMPLED)) {
        CHECK(0, "allocation");
        free(blk);
        tk_free(&a);
        tk_free(&b);
        return;
    }
    moved = (unsigned char *)blk + lbm__track_part(NX, NY, N, LBM__TK_MOVED);
    for (q = 0; q < N; ++q) {
        double sp = q % 10 == 0 ? 1e-3 : 1e-5 * pow(30, tk_rand(&s)), an = 6.283185307179586 * tk_rand(&s);
        X[q] = (lbm_real)(4 + (NX - 8) * tk_rand(&s));
        Y[q] = (lbm_real)(NY * tk_rand(&s));
        R[q] = (lbm_real)(0.8 + 2.4 * tk_rand(&s));
        vx[q] = sp * cos(an);
        vy[q] = sp * sin(an);
        prev[q] = 0;
    }
    d.n = N; d.x = X; d.y = Y; d.r = R;
    for (call = 0; call < CALLS && same && st == LBM_OK; ++call) {
        for (q = 0; q < N && call > 0; ++q) {
            X[q] = (lbm_real)((double)X[q] + vx[q]);
            Y[q] = (lbm_real)((double)Y[q] + vy[q]);
        }
        st = lbm_psm_map(&a.g, &d, a.type, a.frac, a.owner);
        if (st == LBM_OK) st = lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb);
        same = tk_same(&a, &b, (size_t)NX * NY);
        for (q = 0; q < N && call > 0; ++q) {
            listed += moved[q] == 3;
            chained += moved[q] == 3 && prev[q] == 3; /* two in a row: the second from bounds carried over */
            if (moved[q]) prev[q] = moved[q];
        }
    }
    CHECK(st == LBM_OK && same, "drifting disks: call %d: status %d, the update %s the full map", call - 1, st,
          same ? "equals" : "differs from");
    CHECK(listed > 100 && chained > 10, "drifting disks: %ld moves decided by the list with cells to recompute, %ld "
                                        "of them right after another", listed, chained);
    printf("  lbm_psm_update, drifting disks: %d calls equal to lbm_psm_map; %ld list moves, %ld chained\n", call,
           listed, chained);
    tk_free(&a);
    tk_free(&b);
    free(blk);
}

/* lbm_psm_update's first test (a move shorter than the clearance: nothing recomputed, the
   reference kept) does not ask lbm__psm_local at the new place. On grids periodic on both
   axes, periods 5 to 12 on one axis, one disk is put with its box right at that axis's
   locality threshold (ceil(X + R) - floor(X - R) + 3 = the period, X - R and X + R integers
   or a few 1e-6 inside them), then moved by a few 1e-6 across it (the box a cell or two
   wider than lbm__psm_local allows: the map takes each cell's image nearest the centre),
   by less than its clearance, and back; at each place the update must equal lbm_psm_map
   bit for bit (the cells within R + 1/2 of the centre, the only ones the disk reaches, are
   the same cells either way, the period being 2R + 3 or more before the move). */
static void test_psm_update_threshold(void) {
    enum { NL = 29, TRIALS = 200 };
    int axis, n, trial, same = 1, st = LBM_OK;
    long crossed = 0, skipped = 0;
    unsigned long s = 2024u;
    for (axis = 0; axis < 2; ++axis)
        for (n = 5; n <= 12 && same && st == LBM_OK; ++n) {
            int NX = axis == 0 ? n : NL, NY = axis == 0 ? NL : n;
            tk_grid a, b;
            lbm_real X[1], Y[1], R[1];
            lbm_disks d = lbm_default_disks();
            size_t tb = lbm_psm_track_bytes(NX, NY, 1);
            double *blk = (double *)calloc(tb / sizeof(double) + 1, sizeof(double));
            const double *TC = blk + lbm__track_part(NX, NY, 1, LBM__TK_CLEAR) / sizeof(double);
            const unsigned char *moved = (const unsigned char *)blk + lbm__track_part(NX, NY, 1, LBM__TK_MOVED);
            memset(&a, 0, sizeof a);
            memset(&b, 0, sizeof b);
            if (!blk || !tk_make(&a, NX, NY, 0, LBM_PSM_AREA_SAMPLED) || !tk_make(&b, NX, NY, 0, LBM_PSM_AREA_SAMPLED)) {
                CHECK(0, "allocation");
                free(blk);
                tk_free(&a);
                tk_free(&b);
                return;
            }
            d.n = 1; d.x = X; d.y = Y; d.r = R;
            for (trial = 0; trial < TRIALS && same && st == LBM_OK; ++trial) {
                double lo = floor(n * tk_rand(&s)) - (trial % 3 == 0 ? n : 0), other = NL * tk_rand(&s);
                double d1 = tk_rand(&s) < 0.3 ? 0 : ldexp(1 + tk_rand(&s), -19);
                double d2 = tk_rand(&s) < 0.3 ? 0 : ldexp(1 + tk_rand(&s), -19), e = ldexp(1, -17);
                double r = (n - 3 - d1 - d2) / 2, c = lo + d1 + r, cx, cy, dist;
                int k, how = (int)(3 * tk_rand(&s));
                *(axis == 0 ? X : Y) = (lbm_real)c;
                *(axis == 0 ? Y : X) = (lbm_real)other;
                R[0] = (lbm_real)r;
                for (k = 0; k < 3 && same && st == LBM_OK; ++k) { /* the place, across the threshold, back */
                    int local0, local1, skip;
                    if (k == 1) {
                        double *p = axis == 0 ? &cx : &cy;
                        *p = (double)(axis == 0 ? X[0] : Y[0]);
                        if (how == 0) *p -= 2 * d1 + e; /* X - R below floor(X - R) */
                        else if (how == 1) *p += 2 * d2 + e; /* X + R above ceil(X + R) */
                        if (axis == 0) X[0] = (lbm_real)cx;
                        else Y[0] = (lbm_real)cy;
                        if (how == 2) R[0] = (lbm_real)((double)R[0] + (d1 > d2 ? d1 : d2) + e); /* both */
                    }
                    if (k == 2) { /* back where it was */
                        *(axis == 0 ? X : Y) = (lbm_real)c;
                        R[0] = (lbm_real)r;
                    }
                    lbm__psm_centre(&b.g, &d, 0, &cx, &cy);
                    local1 = lbm__psm_local(&b.g, cx, cy, (double)R[0]);
                    {
                        const double *TX = blk + lbm__track_part(NX, NY, 1, LBM__TK_X) / sizeof(double);
                        const double *TY = blk + lbm__track_part(NX, NY, 1, LBM__TK_Y) / sizeof(double);
                        const double *TR = blk + lbm__track_part(NX, NY, 1, LBM__TK_R) / sizeof(double);
                        local0 = lbm__psm_local(&b.g, TX[0], TY[0], TR[0]);
                        dist = sqrt((cx - TX[0]) * (cx - TX[0]) + (cy - TY[0]) * (cy - TY[0])) + fabs((double)R[0] - TR[0]);
                    }
                    skip = k > 0 && local0 && !local1 && TC[0] > 0 && dist > 0 && dist < TC[0];
                    st = lbm_psm_map(&a.g, &d, a.type, a.frac, a.owner);
                    if (st == LBM_OK) st = lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb);
                    same = tk_same(&a, &b, (size_t)NX * NY);
                    crossed += k == 1 && local0 && !local1;
                    skipped += skip && moved[0] == 0;
                }
            }
            CHECK(st == LBM_OK && same, "a box at the locality threshold, axis %d, period %d: trial %d, step status %d, "
                                        "the update %s the full map", axis, n, trial - 1, st,
                  same ? "equals" : "differs from");
            tk_free(&a);
            tk_free(&b);
            free(blk);
        }
    CHECK(skipped > 100, "moves across the locality threshold within the clearance (nothing recomputed): %ld of %ld",
          skipped, crossed);
    printf("  lbm_psm_update, boxes at the locality threshold: %ld moves across it, %ld of them within the "
           "clearance (kept), each equal to lbm_psm_map\n", crossed, skipped);
}

static void test_psm_update(void) {
#ifdef _OPENMP
    enum { NY = 29, CALLS = 40 }; /* every call starts threads: fewer calls */
#else
    enum { NY = 29, CALLS = 300 };
#endif
    static const int nxs[3] = {141, 41, 77}; /* rows of 3, 1 and 2 words of the block's bits */
    int kind, area, fails = 0, calls = 0;
    long recomputed = 0, considered = 0, short_moves = 0, kept = 0, listed = 0, listed_kept = 0;
    for (kind = 0; kind < 3; ++kind)
        for (area = 0; area < 2; ++area) {
            int NX = nxs[kind];
            size_t n = (size_t)NX * NY;
            tk_grid a, b;
            lbm_real X[TK_N], Y[TK_N], R[TK_N], X0[TK_N], Y0[TK_N], R0[TK_N], fx[TK_N], fy[TK_N], tq[TK_N];
            lbm_disks d = lbm_default_disks();
            unsigned long s = 12345u + 77u * (unsigned long)(kind * 2 + area);
            size_t tb = lbm_psm_track_bytes(NX, NY, TK_N);
            double *blk = (double *)calloc(tb / sizeof(double) + 1, sizeof(double));
            int call, same = 1, st = LBM_OK;
            if (!tk_make(&a, NX, NY, kind, area) || !tk_make(&b, NX, NY, kind, area) || !blk || tb == 0) {
                CHECK(0, "allocation");
                return;
            }
            tk_disks(X, Y, R, NX, NY, &s);
            memcpy(X0, X, sizeof X);
            memcpy(Y0, Y, sizeof Y);
            memcpy(R0, R, sizeof R);
            d.n = TK_N; d.x = X; d.y = Y; d.r = R; d.fx = fx; d.fy = fy; d.torque = tq;
            for (call = 0; call < CALLS && same && st == LBM_OK; ++call) {
                unsigned char *moved = (unsigned char *)blk + lbm__track_part(NX, NY, TK_N, LBM__TK_MOVED);
                const double *TX = blk + lbm__track_part(NX, NY, TK_N, LBM__TK_X) / sizeof(double);
                const double *TY = blk + lbm__track_part(NX, NY, TK_N, LBM__TK_Y) / sizeof(double);
                const double *TR = blk + lbm__track_part(NX, NY, TK_N, LBM__TK_R) / sizeof(double);
                const double *TC = blk + lbm__track_part(NX, NY, TK_N, LBM__TK_CLEAR) / sizeof(double);
                double shift[TK_N]; /* |dX| + |dY| + |dR| from where each disk was last recomputed, -1: not short */
                int q;
                if (call > 0) tk_move(X, Y, R, X0, Y0, R0, NX, NY, &s);
                for (q = 0; q < TK_N && call > 0; ++q) { /* the moves lbm_psm_update follows sub-centre by sub-centre */
                    double cx, cy;
                    lbm__psm_centre(&b.g, &d, q, &cx, &cy);
                    shift[q] = fabs(cx - TX[q]) + fabs(cy - TY[q]) + fabs((double)R[q] - TR[q]);
                    if (!(TC[q] > 0 && shift[q] <= 1 && lbm__psm_local(&b.g, cx, cy, (double)R[q]))) shift[q] = -1;
                }
                if (call > 0 && tk_rand(&s) < 0.2) { /* the host turns cells solid or back (lbm_cover_cell) */
                    int k;
                    for (k = 0; k < 6; ++k) {
                        size_t cc = (size_t)(tk_rand(&s) * (double)n);
                        unsigned char t = a.type[cc] == LBM_SOLID ? LBM_FLUID : a.type[cc] == LBM_POROUS ? LBM_POROUS
                                                                                                          : LBM_SOLID;
                        a.type[cc] = b.type[cc] = t;
                    }
                }
                TK_THREADS(1);
                st = lbm_psm_map(&a.g, &d, a.type, a.frac, a.owner);
                TK_THREADS(2);
                if (st == LBM_OK) st = lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb);
                TK_THREADS(1);
                same = tk_same(&a, &b, n);
#ifdef TK_DEBUG
                if (!same) { size_t cc; for (cc = 0; cc < n; ++cc) if (a.type[cc] != b.type[cc] || a.frac[cc] != b.frac[cc] || a.owner[cc] != b.owner[cc]) printf("cell %zu (%zu,%zu): type %d %d frac %.17g %.17g owner %d %d\n", cc, cc % NX, cc / NX, a.type[cc], b.type[cc], (double)a.frac[cc], (double)b.frac[cc], a.owner[cc], b.owner[cc]); }
#endif
                ++calls;
                if (call > 0)
                    for (q = 0; q < TK_N; ++q) {
                        double cx, cy, dx, dy;
                        recomputed += moved[q] == 1 || moved[q] == 3, ++considered;
                        short_moves += (moved[q] == 1 || moved[q] == 3) && shift[q] >= 0;
                        /* past the clearance, no sub-centre changed sides: nothing recomputed, the
                           reference kept (or moved to the new place, moved[q] 2) */
                        lbm__psm_centre(&b.g, &d, q, &cx, &cy);
                        dx = cx - TX[q];
                        dy = cy - TY[q];
                        kept += moved[q] == 2 || (!moved[q] && shift[q] >= 0 &&
                                                  !(sqrt(dx * dx + dy * dy) + fabs((double)R[q] - TR[q]) < TC[q]));
                        /* moves the list decided: cells of its sub-centres marked (3), or none (0) */
                        listed += moved[q] == 3;
                        listed_kept += !moved[q] && shift[q] >= 0 && !(sqrt(dx * dx + dy * dy) + fabs((double)R[q] - TR[q]) < TC[q]);
                    }
            }
            if (!CHECK(st == LBM_OK && same, "grid kind %d, area %d: call %d: status %d, the update %s the full map",
                       kind, area, call - 1, st, same ? "equals" : "differs from"))
                ++fails;
            CHECK(b.g.psm_frac == b.frac && b.g.psm_owner == b.owner && b.g.disks == &d, "the update sets the grid's views");
            if (kind == 0 && area == 0) { /* refusals: nothing changed */
                unsigned char *keep = (unsigned char *)malloc(tb);
                lbm_real *kf = (lbm_real *)malloc(n * sizeof(lbm_real));
                if (keep && kf) {
                    memcpy(keep, blk, tb);
                    memcpy(kf, b.frac, n * sizeof(lbm_real));
                    X[7] = (lbm_real)(X[7] + 1.5);
                    CHECK(lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, NULL, tb) == LBM_ERR_WORK_SIZE, "NULL block");
                    CHECK(lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb - 1) == LBM_ERR_WORK_SIZE,
                          "short block");
                    CHECK(lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, (unsigned char *)blk + 1, tb) ==
                              LBM_ERR_INVALID_ARGUMENT,
                          "misaligned block");
                    X[8] = (lbm_real)NAN;
                    CHECK(lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb) == LBM_ERR_NON_FINITE, "NaN centre");
                    X[8] = X0[8];
                    CHECK(!memcmp(keep, blk, tb) && !memcmp(kf, b.frac, n * sizeof(lbm_real)),
                          "failed calls change neither the block nor the fractions");
                    CHECK(lbm_psm_map(&a.g, &d, a.type, a.frac, a.owner) == LBM_OK &&
                              lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb) == LBM_OK && tk_same(&a, &b, n),
                          "after the refusals the update still equals the map");
                }
                free(keep);
                free(kf);
            }
            tk_free(&a);
            tk_free(&b);
            free(blk);
        }
    { /* a disk far beyond an open edge (1e17 cells: sub-rows there are not one apart) ends the call */
        tk_grid a, b;
        lbm_real X[1] = {5}, Y[1] = {(lbm_real)1e17}, R[1] = {2};
        lbm_disks d = lbm_default_disks();
        size_t tb = lbm_psm_track_bytes(41, 29, 1);
        double *blk = (double *)calloc(tb / sizeof(double) + 1, sizeof(double));
        int k, ok;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        ok = blk && tk_make(&a, 41, 29, 2, 0) && tk_make(&b, 41, 29, 2, 0);
        d.n = 1; d.x = X; d.y = Y; d.r = R;
        for (k = 0; ok && k < 3; ++k) { /* the full map, a move, then the disk 1e17 cells along the periodic x axis */
            if (k == 1) Y[0] = (lbm_real)(1e17 + 1e3);
            if (k == 2) { X[0] = (lbm_real)-1e17; Y[0] = 14; }
            ok = lbm_psm_map(&a.g, &d, a.type, a.frac, a.owner) == LBM_OK &&
                 lbm_psm_update(&b.g, &d, b.type, b.frac, b.owner, blk, tb) == LBM_OK && tk_same(&a, &b, 41 * 29);
        }
        CHECK(ok, "a disk 1e17 cells away: the update returns and equals the map");
        tk_free(&a);
        tk_free(&b);
        free(blk);
    }
    {
        tk_grid a;
        unsigned long s = 4242u;
        memset(&a, 0, sizeof a);
        if (tk_make(&a, 141, 29, 0, LBM_PSM_AREA_SAMPLED)) {
            int bad = tk_gaps(&a.g, &s);
            CHECK(bad == 0, "the gaps of a disk's groups of sub-rows bound the distance to their sub-centres: %d of 400 "
                            "disks wrong", bad);
            bad = tk_near(&a.g, &s);
            CHECK(bad == 0, "a disk's list of the sub-centres nearest its circle, and the bound for the rest: %d of 400 "
                            "disks wrong", bad);
        } else
            CHECK(0, "allocation");
        tk_free(&a);
    }
    CHECK(lbm_psm_track_bytes(0, 5, 3) == 0 && lbm_psm_track_bytes(5, 5, -1) == 0 && lbm_psm_track_bytes(5, 5, 0) > 0,
          "lbm_psm_track_bytes refuses invalid counts");
    CHECK(short_moves > recomputed / 8, "short moves past the clearance followed sub-centre by sub-centre: %ld of %ld",
          short_moves, recomputed);
    CHECK(kept > short_moves / 8, "short moves past the clearance with no sub-centre changing sides: %ld", kept);
    CHECK(listed > 0 && listed_kept > 0, "moves decided by the list of nearest sub-centres: %ld with cells to recompute, "
                                         "%ld with none", listed, listed_kept);
    printf("  lbm_psm_update: %d calls on 6 grids, %s; %ld of %ld disk-calls recomputed (%.0f%%), %ld of them "
           "short moves; %ld short moves past the clearance changed no sub-centre's side\n", calls,
           fails ? "DIFFERS" : "every one equal to lbm_psm_map", recomputed, considered,
           considered ? 100.0 * (double)recomputed / (double)considered : 0.0, short_moves, kept);
}

#undef TK_THREADS
#undef TK_N

#endif /* LBM_TRACK_H */
