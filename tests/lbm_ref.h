/* lbm_ref.h - the reference for tests/test_lbm.c: the two-grid D2Q9 step lbm.h had
   before it streamed in place (pull from f, collide, write f_next, swap), by its
   per-cell path, with its own two population arrays, its own budgets and disk forces,
   reading the parameters, cell types, disks and partially saturated map of an lbm_grid.
   The code below is that step's, the internal names prefixed ref__ instead of lbm__;
   only the storage changed: the state is f[i][c], post-collision, natural order.
   Include after lbm.h. */
#ifndef LBM_REF_H
#define LBM_REF_H

typedef struct ref_grid {
    int nx, ny;
    lbm_real *f[9], *f_next[9];       /* the state and the second buffer */
    lbm_real *pfx, *pfy, *ptq;        /* per cell: a partial cell's force and torque */
    lbm_real *dfx, *dfy, *dtq;        /* per disk: force and torque of the last step */
    double outflow[2], outflow_y[2], added, removed, wall_force[2];
    long steps;
    /* copied from the lbm_grid before each step (ref_sync) */
    const unsigned char *type;
    const lbm_real *sigma;
    lbm_real sigma_all;
    int collision;
    lbm_real tau, magic, force[2], u_wall[2], rho_wall;
    lbm_edge left, right, bottom, top;
    const int *obstacle;
    int n_obstacles;
    const lbm_real *obstacle_ux, *obstacle_uy;
    const lbm_disks *disks;
    const lbm_real *psm_frac;
    const int *psm_owner;
} ref_grid;

static int ref__finite(double v) { return v == v && v - v == 0; }
static int ref__type(const ref_grid *g, size_t c) { return g->type ? (int)g->type[c] : LBM_FLUID; }
static int ref__fluidlike(int t) { return t == LBM_FLUID || t == LBM_POROUS || t == LBM_PARTIAL; }
static int ref__known_type(int t) { return t >= 0 && t < LBM__N_TYPES; }
static lbm_real ref__sigma(const ref_grid *g, size_t c) { return g->sigma ? g->sigma[c] : g->sigma_all; }
static int ref__xperiodic(const ref_grid *g) { return g->left.kind == LBM_EDGE_PERIODIC; }
static int ref__yperiodic(const ref_grid *g) { return g->bottom.kind == LBM_EDGE_PERIODIC; }

static double ref__nearest(double r, int n) {
    if (!(fabs(r) <= n)) r = fmod(r, (double)n);
    return r - n * floor(r / n + 0.5);
}


typedef struct ref__coll {
    lbm_real wp, wm;   /* omega+, omega- */
    lbm_real ap, am;   /* 1 - omega+/2, 1 - omega-/2 (forcing factors) */
    lbm_real fx, fy;   /* force density */
} ref__coll;

static ref__coll ref__coll_make(const ref_grid *g) {
    ref__coll k;
    double wp = 1.0 / (double)g->tau, wm = wp;
    if (g->collision == LBM_TRT) wm = 1.0 / ((double)g->magic / ((double)g->tau - 0.5) + 0.5);
    k.wp = (lbm_real)wp;
    k.wm = (lbm_real)wm;
    k.ap = (lbm_real)(1 - 0.5 * wp);
    k.am = (lbm_real)(1 - 0.5 * wm);
    k.fx = g->force[0];
    k.fy = g->force[1];
    return k;
}

/* one pair (i, j = -i) with c_i = (CX, CY), weight W: TRT split into even / odd
   parts; uses the locals of REF__COLLIDE (names ending in an underscore) */
#define REF__PAIR(fi, fj, CX, CY, W)                                               \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_, cf_ = (CX) * fx_ + (CY) * fy_;     \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real sp_ = (W) * (9 * cu_ * cf_ - 3 * uf_);                            \
        lbm_real sm_ = (W) * 3 * cf_;                                              \
        lbm_real dp_ = ap_ * sp_ - wp_ * ((lbm_real)0.5 * ((fi) + (fj)) - eqp_);   \
        lbm_real dm_ = am_ * sm_ - wm_ * ((lbm_real)0.5 * ((fi) - (fj)) - eqm_);   \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
        ssp_ += sp_;                                                               \
    } while (0)
/* the same without a body force (F = 0): the same arithmetic minus the terms that are
   exactly zero then, so the results are the same numbers (for the fast kernel) */
#define REF__PAIR_NF(fi, fj, CX, CY, W)                                            \
    do {                                                                           \
        lbm_real cu_ = (CX) * ux_ + (CY) * uy_;                                    \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);       \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                      \
        lbm_real dp_ = wp_ * (eqp_ - (lbm_real)0.5 * ((fi) + (fj)));               \
        lbm_real dm_ = wm_ * (eqm_ - (lbm_real)0.5 * ((fi) - (fj)));               \
        (fi) += dp_ + dm_;                                                         \
        (fj) += dp_ - dm_;                                                         \
        seq_ += eqp_;                                                              \
    } while (0)

/* Collides f0..f8 (lvalues) in place; sets rho_out and usq_out = |u|^2. */
#define REF__COLLIDE(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)          \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm, ap_ = (k).ap, am_ = (k).am;         \
        const lbm_real fx_ = (k).fx, fy_ = (k).fy;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, uf_, seq_, ssp_;                \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = (jx_ + (lbm_real)0.5 * fx_) * inv_;                                      \
        uy_ = (jy_ + (lbm_real)0.5 * fy_) * inv_;                                      \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        uf_ = ux_ * fx_ + uy_ * fy_;                                                   \
        seq_ = 0;                                                                      \
        ssp_ = 0;                                                                      \
        REF__PAIR(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                                \
        REF__PAIR(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                                \
        REF__PAIR(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                               \
        REF__PAIR(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                              \
        /* rest: f_0^eq = rho - sum of the others, S_0 = -sum of the others, so that */ \
        /* mass is conserved without the bias of the rounded weights */                \
        f0 += ap_ * (-2 * ssp_) - wp_ * (f0 - (rho_ - 2 * seq_));                      \
    } while (0)

/* REF__COLLIDE for F = 0 (k's force is ignored) */
#define REF__COLLIDE_NF(k, f0, f1, f2, f3, f4, f5, f6, f7, f8, rho_out, usq_out)       \
    do {                                                                               \
        const lbm_real wp_ = (k).wp, wm_ = (k).wm;                                     \
        lbm_real rho_, jx_, jy_, inv_, ux_, uy_, u15_, seq_;                           \
        rho_ = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8;                             \
        jx_ = f1 - f3 + f5 - f6 - f7 + f8;                                             \
        jy_ = f2 - f4 + f5 + f6 - f7 - f8;                                             \
        inv_ = 1 / rho_;                                                               \
        ux_ = jx_ * inv_;                                                              \
        uy_ = jy_ * inv_;                                                              \
        rho_out = rho_;                                                                \
        usq_out = ux_ * ux_ + uy_ * uy_;                                               \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_);                                \
        seq_ = 0;                                                                      \
        REF__PAIR_NF(f1, f3, 1, 0, (lbm_real)(1.0 / 9.0));                             \
        REF__PAIR_NF(f2, f4, 0, 1, (lbm_real)(1.0 / 9.0));                             \
        REF__PAIR_NF(f5, f7, 1, 1, (lbm_real)(1.0 / 36.0));                            \
        REF__PAIR_NF(f6, f8, -1, 1, (lbm_real)(1.0 / 36.0));                           \
        f0 += wp_ * ((rho_ - 2 * seq_) - f0);                                          \
    } while (0)


typedef struct ref__acc {
    double out[4], in[4];   /* mass streamed out / let in through left, right, bottom, top edge */
    double wf[2];           /* momentum given to solid cells */
    double psm_abs;         /* sum of |force| + |torque| of the partial cells (finite: so is every
                               disk's sum) */
    lbm_real *pfx, *pfy, *ptq; /* per cell: force and torque of a partial cell (work block) */
    int neg, nonfinite, badcell, badlabel, badedge;
} ref__acc;

/* the stability flags of one cell from its density, |u|^2 and the sum of its new
   populations (finite iff all nine are) */
static void ref__flag(ref__acc *a, lbm_real rho, lbm_real usq, lbm_real sum) {
    a->neg |= !(rho > 0);
    a->nonfinite |= !(usq + (sum - sum) <= (lbm_real)1e30);
}
static lbm_real ref__sum9(const lbm_real *f) {
    return ((f[0] + f[1]) + (f[2] + f[3])) + ((f[4] + f[5]) + (f[6] + f[7])) + f[8];
}


/* Velocity of wall cell s: per label when the labels' velocities are given, else
   u_wall. Returns 0 (and u_wall) for a label outside [-1, n_obstacles). */
static int ref__wall_u(const ref_grid *g, size_t s, lbm_real *ux, lbm_real *uy) {
    int k = g->obstacle_ux && g->obstacle_uy && g->obstacle ? g->obstacle[s] : -1;
    int ok = k >= -1 && k < g->n_obstacles;
    if (!ok) k = -1;
    *ux = k >= 0 ? g->obstacle_ux[k] : g->u_wall[0];
    *uy = k >= 0 ? g->obstacle_uy[k] : g->u_wall[1];
    return ok;
}

/* Pulled value of population i at cell (x, y): streamed from x - c_i, or bounced
   back if that cell is solid (momentum exchange into a->wf). Returns 0 when the
   source lies outside a non-periodic edge (the boundary condition sets it). */
static int ref__pull(const ref_grid *g, int x, int y, int i, ref__acc *a, lbm_real *v) {
    int nx = g->nx, ny = g->ny, cx = lbm_cx(i), cy = lbm_cy(i), xs = x - cx, ys = y - cy, t;
    size_t s, c = (size_t)x + (size_t)nx * (size_t)y;
    if (xs < 0 || xs >= nx) {
        if (!ref__xperiodic(g)) return 0;
        xs = xs < 0 ? xs + nx : xs - nx;
    }
    if (ys < 0 || ys >= ny) {
        if (!ref__yperiodic(g)) return 0;
        ys = ys < 0 ? ys + ny : ys - ny;
    }
    s = (size_t)xs + (size_t)nx * (size_t)ys;
    t = ref__type(g, s);
    if (ref__fluidlike(t)) {
        *v = g->f[i][s];
    } else {
        lbm_real back = g->f[lbm_opposite(i)][c], val = back;
        if (t == LBM_MOVING_WALL) {
            lbm_real wx, wy;
            if (!ref__wall_u(g, s, &wx, &wy) && a) a->badlabel = 1;
            val += 6 * lbm_weight(i) * g->rho_wall * ((lbm_real)cx * wx + (lbm_real)cy * wy);
        }
        *v = val;
        if (a) {
            a->wf[0] -= (double)cx * ((double)back + (double)val);
            a->wf[1] -= (double)cy * ((double)back + (double)val);
        }
    }
    return 1;
}

/* Zou-He for the edge column; side 0: x = 0 (unknowns 1, 5, 8), 1: x = nx-1 (3, 6, 7).
   Returns 0 for a velocity edge whose normal velocity (from the profile) is not in
   (-1, 1): the density out / (1 -+ u) would not be positive and finite. */
static int ref__zou_he(const lbm_edge *e, int side, int y, lbm_real *f) {
    lbm_real ux, uy = e->uy, rho, known = f[0] + f[2] + f[4], tr = (lbm_real)0.5 * (f[2] - f[4]);
    if (e->kind == LBM_EDGE_VELOCITY) {
        ux = e->ux_profile ? e->ux_profile[y] : e->ux;
        if (!(fabs((double)ux) < 1)) return 0;
    }
    if (side == 0) {
        lbm_real out = known + 2 * (f[3] + f[6] + f[7]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            rho = out / (1 - ux);
        } else {
            rho = e->rho;
            ux = 1 - out / rho;
        }
        f[1] = f[3] + (lbm_real)(2.0 / 3.0) * rho * ux;
        f[5] = f[7] - tr + (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
        f[8] = f[6] + tr + (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
    } else {
        lbm_real out = known + 2 * (f[1] + f[5] + f[8]);
        if (e->kind == LBM_EDGE_VELOCITY) {
            rho = out / (1 + ux);
        } else {
            rho = e->rho;
            ux = out / rho - 1;
        }
        f[3] = f[1] - (lbm_real)(2.0 / 3.0) * rho * ux;
        f[7] = f[5] + tr - (lbm_real)(1.0 / 6.0) * rho * ux - (lbm_real)0.5 * rho * uy;
        f[6] = f[8] - tr - (lbm_real)(1.0 / 6.0) * rho * ux + (lbm_real)0.5 * rho * uy;
    }
    return 1;
}

/* Zou-He on any edge; side 0..3: left, right, bottom, top; pos: the row (x edges) or
   column (y edges) of the cell. A y edge is the x edge of the transposed lattice
   (x <-> y swaps the directions 1 <-> 2, 3 <-> 4, 6 <-> 8). Returns ref__zou_he's. */
static int ref__zou_he_side(const lbm_edge *e, int side, int pos, lbm_real *f) {
    lbm_edge t;
    lbm_real ft[9];
    int i, P[9], ok;
    if (side < 2) return ref__zou_he(e, side, pos, f);
    for (i = 0; i < 9; ++i) P[i] = i == 1 ? 2 : i == 2 ? 1 : i == 3 ? 4 : i == 4 ? 3 : i == 6 ? 8 : i == 8 ? 6 : i;
    t = *e;
    t.ux = e->kind == LBM_EDGE_VELOCITY && e->uy_profile ? e->uy_profile[pos] : e->uy;
    t.uy = e->ux;
    t.ux_profile = NULL;
    for (i = 0; i < 9; ++i) ft[i] = f[P[i]];
    ok = ref__zou_he(&t, side - 2, pos, ft);
    for (i = 0; i < 9; ++i) f[P[i]] = ft[i];
    return ok;
}

/* The open-outflow unknowns of edge cell c = (x, y): the ghost column (row) outside
   copies the edge column (row): an unknown whose ghost source lies in a solid cell is
   bounced back; the others are copied from the neighbouring column (row) (zero
   gradient). un: the three unknown directions. */
static void ref__outflow(const ref_grid *g, int side, int x, int y, size_t c, const int *un, lbm_real *f) {
    int xn = side == 0 ? x + 1 : side == 1 ? x - 1 : x;
    int yn = side == 2 ? y + 1 : side == 3 ? y - 1 : y;
    int j;
    for (j = 0; j < 3; ++j) {
        int i = un[j], xs = x, ys = y;
        if (side < 2) {
            ys = y - lbm_cy(i);
            if (ys < 0) ys += g->ny;
            if (ys >= g->ny) ys -= g->ny;
        } else {
            xs = x - lbm_cx(i);
            if (xs < 0) xs += g->nx;
            if (xs >= g->nx) xs -= g->nx;
        }
        if (!ref__fluidlike(ref__type(g, (size_t)xs + (size_t)g->nx * (size_t)ys)))
            f[i] = g->f[lbm_opposite(i)][c];
        else if (!ref__pull(g, xn, yn, i, NULL, &f[i]))
            f[i] = 0;
    }
}

/* The edge condition of cell (x, y) on side 0..3 (left, right, bottom, top): sets
   its three unknowns and books what crossed the edge. */
static void ref__edge(const ref_grid *g, int side, int x, int y, size_t c, lbm_real *f, ref__acc *a) {
    const lbm_edge *e = side == 0 ? &g->left : side == 1 ? &g->right : side == 2 ? &g->bottom : &g->top;
    int un[3], ou[3], i, j = 0, m = 0;
    /* unknowns: the three directions pointing into the domain; ou: the three pointing
       out (both in increasing order, the order of the mass ledger's sums) */
    for (i = 1; i < 9; ++i) {
        int cn = side == 0 ? lbm_cx(i) : side == 1 ? -lbm_cx(i) : side == 2 ? lbm_cy(i) : -lbm_cy(i);
        if (cn == 1) un[j++] = i;
        if (cn == -1) ou[m++] = i;
    }
    if (e->kind == LBM_EDGE_OUTFLOW) ref__outflow(g, side, x, y, c, un, f);
    else if (!ref__zou_he_side(e, side, side < 2 ? y : x, f)) a->badedge = 1;
    for (j = 0; j < 3; ++j) {
        a->out[side] += (double)g->f[ou[j]][c];
        a->in[side] += (double)f[un[j]];
    }
}


/* the arm (rx, ry) from disk q's centre to cell (x, y) (nearest periodic image) and
   the disk's velocity u_s = v + omega x r there */
static void ref__solid_velocity(const ref_grid *g, const lbm_disks *d, int q, int x, int y, double *rx, double *ry,
                                double *usx, double *usy) {
    double om = d->omega ? (double)d->omega[q] : 0;
    *rx = x - (double)d->x[q];
    *ry = y - (double)d->y[q];
    if (ref__xperiodic(g)) *rx = ref__nearest(*rx, g->nx);
    if (ref__yperiodic(g)) *ry = ref__nearest(*ry, g->ny);
    *usx = (d->vx ? (double)d->vx[q] : 0) - om * *ry;
    *usy = (d->vy ? (double)d->vy[q] : 0) + om * *rx;
}

static void ref__psm(const ref_grid *g, const ref__coll *k, int x, int y, size_t c, lbm_real *f, ref__acc *a,
                     lbm_real *rho_out, lbm_real *usq_out) {
    const lbm_disks *d = g->disks;
    int q = d && g->psm_owner && g->psm_frac ? g->psm_owner[c] : -1, i;
    double eps, tm = (double)g->tau - 0.5, B;
    double rx, ry, usx, usy, Fx = 0, Fy = 0, tq;
    lbm_real fc[9], f0[9], feq[9], feqs[9], rho = 0, jx = 0, jy = 0, ux, uy, usq;
    if (q < 0 || q >= d->n || !((double)g->psm_frac[c] >= 0 && (double)g->psm_frac[c] <= 1)) {
        a->badcell = 1;
        *rho_out = 1;
        *usq_out = 0;
        return;
    }
    eps = (double)g->psm_frac[c];
    B = eps * tm / ((1 - eps) + tm);
    ref__solid_velocity(g, d, q, x, y, &rx, &ry, &usx, &usy);
    for (i = 0; i < 9; ++i) {
        fc[i] = f[i];
        rho += f[i];
    }
    jx = f[1] - f[3] + f[5] - f[6] - f[7] + f[8]; /* sum c_i f_i, in the order of i */
    jy = f[2] - f[4] + f[5] + f[6] - f[7] - f[8];
    ux = (jx + (lbm_real)0.5 * k->fx) / rho;
    uy = (jy + (lbm_real)0.5 * k->fy) / rho;
    lbm_equilibrium(rho, ux, uy, feq);
    lbm_equilibrium(rho, (lbm_real)usx, (lbm_real)usy, feqs);
    REF__COLLIDE(*k, fc[0], fc[1], fc[2], fc[3], fc[4], fc[5], fc[6], fc[7], fc[8], rho, usq);
    for (i = 0; i < 9; ++i) f0[i] = f[i];
    for (i = 0; i < 9; ++i) {
        int o = lbm_opposite(i);
        double om = (double)f0[o] - (double)feq[o] + (double)feqs[i] - (double)f0[i];
        f[i] = (lbm_real)((double)f0[i] + (1 - B) * ((double)fc[i] - (double)f0[i]) + B * om);
        Fx -= B * om * lbm_cx(i);
        Fy -= B * om * lbm_cy(i);
    }
    tq = rx * Fy - ry * Fx;
    a->pfx[c] = (lbm_real)Fx;
    a->pfy[c] = (lbm_real)Fy;
    a->ptq[c] = (lbm_real)tq;
    a->psm_abs += fabs(Fx) + fabs(Fy) + fabs(tq);
    *rho_out = rho;
    *usq_out = usq;
}

/* Brinkman drag F_d = -rho sigma u inside Guo's force; with u = (j + (F_b + F_d)/2)/rho
   solved for u: u = (j + F_b/2) / (rho (1 + sigma/2)). A drag outside [0, 2) has no
   steady solution: refused (a->badcell). */
static void ref__porous(const ref_grid *g, const ref__coll *k, size_t c, lbm_real *f, ref__acc *a,
                        lbm_real *rho_out, lbm_real *usq_out) {
    ref__coll kp = *k;
    lbm_real jx = 0, jy = 0, sg = ref__sigma(g, c), den;
    int i;
    for (i = 0; i < 9; ++i) {
        jx += (lbm_real)lbm_cx(i) * f[i];
        jy += (lbm_real)lbm_cy(i) * f[i];
    }
    if (!(sg >= 0 && sg < 2)) a->badcell = 1;
    den = 1 + (lbm_real)0.5 * sg;
    kp.fx = k->fx - sg * (jx + (lbm_real)0.5 * k->fx) / den;
    kp.fy = k->fy - sg * (jy + (lbm_real)0.5 * k->fy) / den;
    REF__COLLIDE(kp, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], *rho_out, *usq_out);
}

/* Collides the gathered populations f of fluid-like cell c = (x, y) of type t, writes
   them to f_next and flags the cell (all nine new populations tested). */
static void ref__collide_cell(const ref_grid *g, const ref__coll *k, int x, int y, size_t c, int t, lbm_real *f,
                              ref__acc *a) {
    lbm_real rho, usq;
    int i;
    if (t == LBM_PARTIAL) ref__psm(g, k, x, y, c, f, a, &rho, &usq);
    else if (t == LBM_POROUS) ref__porous(g, k, c, f, a, &rho, &usq);
    else REF__COLLIDE(*k, f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], rho, usq);
    ref__flag(a, rho, usq, ref__sum9(f));
    for (i = 0; i < 9; ++i) g->f_next[i][c] = f[i];
}


/* Any cell: solid cells get zeros, cells of an unknown type are refused (a->badcell);
   fluid cells gather with bounce-back and edges. */
static void ref__cell(const ref_grid *g, const ref__coll *k, int x, int y, ref__acc *a) {
    size_t c = (size_t)x + (size_t)g->nx * (size_t)y;
    lbm_real f[9];
    int i, side = -1, t = ref__type(g, c);
    if (!ref__known_type(t)) {
        a->badcell = 1;
        return;
    }
    if (!ref__fluidlike(t)) {
        for (i = 0; i < 9; ++i) g->f_next[i][c] = 0;
        return;
    }
    for (i = 0; i < 9; ++i)
        if (!ref__pull(g, x, y, i, a, &f[i])) f[i] = 0;
    if (!ref__xperiodic(g)) {
        if (x == 0) side = 0;
        else if (x == g->nx - 1) side = 1;
    } else if (!ref__yperiodic(g)) {
        if (y == 0) side = 2;
        else if (y == g->ny - 1) side = 3;
    }
    if (side >= 0) ref__edge(g, side, x, y, c, f, a);
    ref__collide_cell(g, k, x, y, c, t, f, a);
}


/* The disks' forces and torques from the partial cells' (after a successful sweep),
   summed in the order of the cells. */
static void ref__disk_forces(ref_grid *g, const ref__acc *a) {
    const lbm_disks *d = g->disks;
    size_t n = lbm_cells(g->nx, g->ny), c;
    int q;
    for (q = 0; q < d->n; ++q) g->dfx[q] = g->dfy[q] = g->dtq[q] = 0;
    if (!g->type) return;
    for (c = 0; c < n; ++c) {
        if (g->type[c] != LBM_PARTIAL) continue;
        q = g->psm_owner[c];
        g->dfx[q] = (lbm_real)((double)g->dfx[q] + (double)a->pfx[c]);
        g->dfy[q] = (lbm_real)((double)g->dfy[q] + (double)a->pfy[c]);
        g->dtq[q] = (lbm_real)((double)g->dtq[q] + (double)a->ptq[c]);
    }
}

/* the status of a finished sweep (LBM_OK: commit it) */
static int ref__sweep_status(const ref__acc *a, const double *next) {
    int i;
    if (a->badcell) return LBM_ERR_BAD_CELL_TYPE;
    if (a->badlabel) return LBM_ERR_INVALID_ARGUMENT;
    if (a->badedge) return LBM_ERR_BAD_EDGE;
    if (a->nonfinite || !ref__finite(a->psm_abs)) return LBM_ERR_NON_FINITE;
    if (a->neg) return LBM_ERR_UNSTABLE;
    for (i = 0; i < 6; ++i)
        if (!ref__finite(next[i])) return LBM_ERR_NON_FINITE;
    return LBM_OK;
}

/* One step of the two-grid pull scheme, every cell by the per-cell path (which the
   two-grid header's fast kernel matched bit for bit), then f and f_next swapped. The
   parameters are taken as valid (lbm_step checks them first); on failure f, the
   budgets, steps and the disk forces are unchanged. */
static int ref_step(ref_grid *g) {
    ref__acc a;
    ref__coll k;
    double next[6];
    int y, x, i, st;
    k = ref__coll_make(g);
    memset(&a, 0, sizeof a);
    a.pfx = g->pfx;
    a.pfy = g->pfy;
    a.ptq = g->ptq;
    for (y = 0; y < g->ny; ++y)
        for (x = 0; x < g->nx; ++x) ref__cell(g, &k, x, y, &a);
    next[0] = g->outflow[0] + (a.out[0] - a.in[0]);
    next[1] = g->outflow[1] + (a.out[1] - a.in[1]);
    next[2] = g->outflow_y[0] + (a.out[2] - a.in[2]);
    next[3] = g->outflow_y[1] + (a.out[3] - a.in[3]);
    next[4] = a.wf[0];
    next[5] = a.wf[1];
    st = ref__sweep_status(&a, next);
    if (st) return st;
    if (g->disks) ref__disk_forces(g, &a);
    for (i = 0; i < 9; ++i) {
        lbm_real *t = g->f[i];
        g->f[i] = g->f_next[i];
        g->f_next[i] = t;
    }
    g->outflow[0] = next[0];
    g->outflow[1] = next[1];
    g->outflow_y[0] = next[2];
    g->outflow_y[1] = next[3];
    g->wall_force[0] = next[4];
    g->wall_force[1] = next[5];
    g->steps += 1;
    return LBM_OK;
}


/* A reference for grid g (its size, with room for nd disks), its state copied from g's. */
static ref_grid ref_make(const lbm_grid *g, int nd) {
    ref_grid r;
    size_t n = lbm_cells(g->nx, g->ny), c;
    int i;
    memset(&r, 0, sizeof r);
    r.nx = g->nx;
    r.ny = g->ny;
    for (i = 0; i < 9; ++i) {
        r.f[i] = (lbm_real *)calloc(n, sizeof(lbm_real));
        r.f_next[i] = (lbm_real *)calloc(n, sizeof(lbm_real));
    }
    r.pfx = (lbm_real *)calloc(n, sizeof(lbm_real));
    r.pfy = (lbm_real *)calloc(n, sizeof(lbm_real));
    r.ptq = (lbm_real *)calloc(n, sizeof(lbm_real));
    r.dfx = (lbm_real *)calloc((size_t)nd + 1, sizeof(lbm_real));
    r.dfy = (lbm_real *)calloc((size_t)nd + 1, sizeof(lbm_real));
    r.dtq = (lbm_real *)calloc((size_t)nd + 1, sizeof(lbm_real));
    for (c = 0; c < n; ++c) {
        lbm_real f[9];
        lbm_populations(g, (long)c, f);
        for (i = 0; i < 9; ++i) r.f[i][c] = f[i];
    }
    memcpy(r.outflow, g->outflow, sizeof r.outflow);
    memcpy(r.outflow_y, g->outflow_y, sizeof r.outflow_y);
    r.added = g->added;
    r.removed = g->removed;
    r.steps = g->steps;
    return r;
}
static void ref_free(ref_grid *r) {
    int i;
    for (i = 0; i < 9; ++i) {
        free(r->f[i]);
        free(r->f_next[i]);
    }
    free(r->pfx); free(r->pfy); free(r->ptq);
    free(r->dfx); free(r->dfy); free(r->dtq);
}
/* the parameters, cell types, disks and partial map of g, for the next ref_step */
static void ref_sync(ref_grid *r, const lbm_grid *g) {
    r->type = g->type;
    r->sigma = g->sigma;
    r->sigma_all = g->sigma_all;
    r->collision = g->collision;
    r->tau = g->tau;
    r->magic = g->magic;
    r->force[0] = g->force[0];
    r->force[1] = g->force[1];
    r->u_wall[0] = g->u_wall[0];
    r->u_wall[1] = g->u_wall[1];
    r->rho_wall = g->rho_wall;
    r->left = g->left;
    r->right = g->right;
    r->bottom = g->bottom;
    r->top = g->top;
    r->obstacle = g->obstacle;
    r->n_obstacles = g->n_obstacles;
    r->obstacle_ux = g->obstacle_ux;
    r->obstacle_uy = g->obstacle_uy;
    r->disks = g->disks;
    r->psm_frac = g->psm_frac;
    r->psm_owner = g->psm_owner;
}
/* lbm_add_mass as the two-grid header applied it: the rest equilibrium w_i dm, f_0
   taking dm minus the other eight, sources in their order (valid arguments taken) */
static void ref_add_mass(ref_grid *r, int n, const long *cell, const lbm_real *dm) {
    int k, i;
    for (k = 0; k < n; ++k) {
        lbm_real a1 = dm[k] * (lbm_real)(1.0 / 9.0), a5 = dm[k] * (lbm_real)(1.0 / 36.0), a0 = dm[k] - (4 * a1 + 4 * a5);
        r->f[0][cell[k]] += a0;
        for (i = 1; i <= 4; ++i) r->f[i][cell[k]] += a1;
        for (i = 5; i <= 8; ++i) r->f[i][cell[k]] += a5;
        r->added += (double)a0 + 4.0 * (double)a1 + 4.0 * (double)a5;
    }
}
/* lbm_cover_cell as the two-grid header did it (type is written by lbm_cover_cell on the
   grid under test, which shares it): the cell's mass minus drop to cell `to`, its whole
   mass to removed, its populations 0 */
static void ref_cover_cell(ref_grid *r, long cell, long to, lbm_real drop) {
    double rho = 0;
    lbm_real ex;
    int i;
    for (i = 0; i < 9; ++i) rho += (double)r->f[i][cell];
    ex = (lbm_real)(rho - (double)drop);
    ref_add_mass(r, 1, &to, &ex);
    for (i = 0; i < 9; ++i) r->f[i][cell] = r->f_next[i][cell] = 0;
    r->removed += rho;
}

/* ---- the partially saturated map and the disks' neighbourhoods by whole-box scans ----

   lbm_psm_map, lbm_release's source list and lbm_sample as the two-grid header had
   them: every cell of each disk's box visited (no row or column skipped), every
   fraction computed by sub-sampling the rows, one thread. */

static double ref__wrap(double x, int n) {
    double r;
    if (x >= 0 && x < n) return x;
    r = fmod(x, (double)n);
    if (r < 0) r += n;
    return r < n ? r : 0;
}
static void ref__disk_rows(double cy, double Y, double R, double *h) {
    int j;
    for (j = 0; j < 8; ++j) {
        double py = cy - 0.5 + (j + 0.5) / 8 - Y, h2 = R * R - py * py;
        h[j] = h2 > 0 ? sqrt(h2) : -1;
    }
}
static double ref__disk_fraction_rows(double cx, double cy, double X, double Y, double R, const double *hr) {
    double dx = fabs(cx - X), dy = fabs(cy - Y), nx_ = dx > 0.5 ? dx - 0.5 : 0, ny_ = dy > 0.5 ? dy - 0.5 : 0;
    double a = cx - 0.5 + 0.5 / 8 - X;
    int j, in = 0;
    if (nx_ * nx_ + ny_ * ny_ >= R * R) return 0;
    if ((dx + 0.5) * (dx + 0.5) + (dy + 0.5) * (dy + 0.5) <= R * R) return 1;
    for (j = 0; j < 8; ++j) {
        double h = hr[j], u, v;
        int lo, hi;
        if (h < 0) continue;
        u = 8 * (-h - a);
        v = 8 * (h - a);
        if (!(v > 0) || !(u < 7)) continue;
        lo = u < 0 ? 0 : (int)u + 1;
        hi = v > 8 ? 7 : ((double)(int)v == v ? (int)v : (int)v + 1) - 1;
        if (hi >= lo) in += hi - lo + 1;
    }
    return in / 64.0;
}
static int ref__cell_range(double x, double r, int n, int periodic, int *lo, int *hi) {
    double a = floor(x - r) - 1, b = ceil(x + r) + 1;
    if (periodic) {
        if (!(b - a + 1 <= n)) { a = floor(x) - n / 2; b = a + n - 1; }
    } else {
        if (a < 0) a = 0;
        if (b > n - 1) b = n - 1;
        if (a > b) return 0;
    }
    *lo = (int)a; *hi = (int)b;
    return 1;
}
static void ref__psm_disk(const lbm_grid *g, int q, double X, double Y, double R, unsigned char *type,
                          lbm_real *frac, int *owner) {
    int xp = g->left.kind == LBM_EDGE_PERIODIC, yp = g->bottom.kind == LBM_EDGE_PERIODIC, ia, ib, ja, jb, i, j, xi0, yj;
    if (!ref__cell_range(X, R, g->nx, xp, &ia, &ib) || !ref__cell_range(Y, R, g->ny, yp, &ja, &jb)) return;
    xi0 = xp ? ((ia % g->nx) + g->nx) % g->nx : ia;
    yj = yp ? ((ja % g->ny) + g->ny) % g->ny : ja;
    for (j = ja; j <= jb; ++j, yj = yj + 1 == g->ny && yp ? 0 : yj + 1) {
        int xi = xi0;
        double hr[8];
        ref__disk_rows(j, Y, R, hr);
        for (i = ia; i <= ib; ++i, xi = xi + 1 == g->nx && xp ? 0 : xi + 1) {
            size_t c = (size_t)xi + (size_t)g->nx * (size_t)yj;
            double e;
            if (type[c] != LBM_FLUID && type[c] != LBM_PARTIAL) continue;
            e = ref__disk_fraction_rows(i, j, X, Y, R, hr);
            if (e > (double)frac[c]) {
                frac[c] = (lbm_real)e;
                owner[c] = q;
                type[c] = LBM_PARTIAL;
            }
        }
    }
}
/* the map of valid disks into type, frac, owner (g gives the size and the edges) */
static void ref_psm_map(const lbm_grid *g, const lbm_disks *d, unsigned char *type, lbm_real *frac, int *owner) {
    size_t n = lbm_cells(g->nx, g->ny), c;
    int q;
    for (c = 0; c < n; ++c) {
        if (type[c] == LBM_PARTIAL) type[c] = LBM_FLUID;
        frac[c] = 0;
        owner[c] = -1;
    }
    for (q = 0; q < d->n; ++q) {
        double X = (double)d->x[q], Y = (double)d->y[q];
        if (g->left.kind == LBM_EDGE_PERIODIC) X = ref__wrap(X, g->nx);
        if (g->bottom.kind == LBM_EDGE_PERIODIC) Y = ref__wrap(Y, g->ny);
        ref__psm_disk(g, q, X, Y, (double)d->r[q], type, frac, owner);
    }
}

/* disk (X, Y, R)'s neighbourhood: its box scanned row by row, the fluid-like cells not
   wholly covered whose centre is within R; cell[k], w[k] (weight 1 - eps), the count */
static size_t ref__neighbourhood(const lbm_grid *g, double X, double Y, double R, long *cell, double *w) {
    int xp = g->left.kind == LBM_EDGE_PERIODIC, yp = g->bottom.kind == LBM_EDGE_PERIODIC, ia, ib, ja, jb, i, j;
    size_t m = 0;
    if (xp) X = ref__wrap(X, g->nx);
    if (yp) Y = ref__wrap(Y, g->ny);
    if (!ref__cell_range(X, R, g->nx, xp, &ia, &ib) || !ref__cell_range(Y, R, g->ny, yp, &ja, &jb)) return 0;
    for (j = ja; j <= jb; ++j)
        for (i = ia; i <= ib; ++i) {
            double dx = i - X, dy = j - Y, e;
            int xi = i < 0 ? i + g->nx : i >= g->nx ? i - g->nx : i, yj = j < 0 ? j + g->ny : j >= g->ny ? j - g->ny : j, t;
            size_t c = (size_t)xi + (size_t)g->nx * (size_t)yj;
            if (dx * dx + dy * dy > R * R) continue;
            t = g->type ? (int)g->type[c] : LBM_FLUID;
            if (!ref__fluidlike(t)) continue;
            e = t == LBM_PARTIAL ? (double)g->psm_frac[c] : 0;
            if (!(e < 1)) continue;
            cell[m] = (long)c;
            w[m++] = 1 - e;
        }
    return m;
}
/* the fluid-like cell nearest the point (X, Y), or -1 */
static long ref__centre_cell(const lbm_grid *g, double X, double Y) {
    int xp = g->left.kind == LBM_EDGE_PERIODIC, yp = g->bottom.kind == LBM_EDGE_PERIODIC;
    double fi, fj;
    size_t c;
    if (xp) X = ref__wrap(X, g->nx);
    if (yp) Y = ref__wrap(Y, g->ny);
    fi = floor(X + 0.5);
    fj = floor(Y + 0.5);
    if (xp && fi >= g->nx) fi = 0;
    if (yp && fj >= g->ny) fj = 0;
    if (!(fi >= 0 && fi < g->nx && fj >= 0 && fj < g->ny)) return -1;
    c = (size_t)fi + (size_t)g->nx * (size_t)fj;
    return ref__fluidlike(g->type ? (int)g->type[c] : LBM_FLUID) ? (long)c : -1;
}
/* lbm_release's source list for valid arguments: entries in cell, dm (room for every
   cell of every box), their count; -1 when a releasing disk finds no fluid */
static long ref_release_list(const lbm_grid *g, const lbm_disks *d, lbm_real reach, const lbm_real *amount, long *cell,
                             lbm_real *dm, double *w) {
    long m = 0;
    int q;
    for (q = 0; q < d->n; ++q) {
        size_t k, count;
        double ws = 0;
        if (amount[q] == 0) continue;
        count = ref__neighbourhood(g, (double)d->x[q], (double)d->y[q], (double)d->r[q] + (double)reach, cell + m, w);
        if (count == 0) {
            long c = ref__centre_cell(g, (double)d->x[q], (double)d->y[q]);
            if (c < 0) return -1;
            cell[m] = c;
            dm[m++] = amount[q];
            continue;
        }
        for (k = 0; k < count; ++k) ws += w[k];
        for (k = 0; k < count; ++k) dm[m + (long)k] = (lbm_real)((double)amount[q] * w[k] / ws);
        m += (long)count;
    }
    return m;
}
/* lbm_sample for valid arguments (every disk active); cell, w: scratch for one box */
static void ref_sample(const lbm_grid *g, const lbm_disks *d, lbm_real reach, lbm_real rho0, lbm_real *excess,
                       long *cell, double *w) {
    int q, i;
    for (q = 0; q < d->n; ++q) {
        double acc = 0, ws = 0;
        size_t count = ref__neighbourhood(g, (double)d->x[q], (double)d->y[q], (double)d->r[q] + (double)reach, cell, w), k;
        for (k = 0; k < count; ++k) {
            lbm_real f[9];
            double rho = 0;
            lbm_populations(g, cell[k], f);
            for (i = 0; i < 9; ++i) rho += (double)f[i];
            acc += w[k] * (rho - (double)rho0);
            ws += w[k];
        }
        if (count == 0) {
            long c = ref__centre_cell(g, (double)d->x[q], (double)d->y[q]);
            if (c >= 0) {
                lbm_real f[9];
                double rho = 0;
                lbm_populations(g, c, f);
                for (i = 0; i < 9; ++i) rho += (double)f[i];
                acc += 1.0 * (rho - (double)rho0);
                ws = 1;
                count = 1;
            }
        }
        excess[q] = count > 0 && ws > 0 ? (lbm_real)(acc / ws) : 0;
    }
}

#undef REF__PAIR
#undef REF__PAIR_NF
#undef REF__COLLIDE
#undef REF__COLLIDE_NF
#endif
