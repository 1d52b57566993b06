/* lbm_ref3d.h - the reference for tests/lbm_inplace3d.h: lbm.h's D3Q19 section as it
   was with two population sets (pull from set cur, collide, write the other set, swap
   when the step succeeded), every function and macro of it renamed (lbm_ -> ref3_,
   lbm__ -> ref3__, LBM__ -> REF3__), with its own grid type ref3_grid3d and its own
   work block (ref3_work_bytes3d), the shared types (lbm_face3d, lbm_spheres3d) and the
   2D helpers taken from lbm.h. Include after lbm.h. */
#ifndef LBM_REF3D_H
#define LBM_REF3D_H
#if defined(__cplusplus)
#define REF3__RESTRICT __restrict
#else
#define REF3__RESTRICT restrict
#endif
#define REF3__Q3 19    /* velocities of D3Q19 */
#define REF3__PAD3 64  /* bytes after each of the 38 population arrays: 38 x 64 < 4096 */

/* one face of a 3D grid: periodic (with its opposite face) or a half-way bounce-back
   wall half a cell beyond the boundary cells, moving with the velocity u (tangential) */

/* spheres (ref3_psm_map3d, ref3_step3d): plain arrays of n values each, lattice units, the
   centre of cell (i, j, k) at (i, j, k) */

typedef struct ref3_grid3d {
    int nx, ny, nz;               /* cells; cell index c = x + nx (y + ny z) */
    void *work;                   /* the work block (caller's, ref3_work_bytes3d bytes) */
    size_t work_bytes;            /* its length */
    const unsigned char *type;    /* LBM_FLUID / LBM_SOLID / LBM_PARTIAL per cell; NULL: all fluid */
    int collision;                /* LBM_BGK or LBM_TRT */
    lbm_real tau;                 /* relaxation time, > 1/2; nu = (tau - 1/2)/3 */
    lbm_real magic;               /* TRT Lambda (default 1/4; 3/16: walls exactly half-way) */
    lbm_real force[3];            /* body force density, Guo's scheme; |force| < 1 each */
    lbm_real rho_wall;            /* density in a moving face wall's term (default 1), > 0 */
    lbm_face3d face[6];           /* x = 0, x = nx - 1, y = 0, y = ny - 1, z = 0, z = nz - 1 */
    /* partially saturated cells (LBM_PARTIAL), set by ref3_psm_map3d */
    const lbm_spheres3d *spheres; /* the spheres whose forces the step returns */
    const lbm_real *psm_frac;     /* solid fraction per cell, in [0, 1] */
    const int *psm_owner;         /* sphere covering each LBM_PARTIAL cell */
    int psm_weight;               /* LBM_PSM_B_TAU (default) or LBM_PSM_B_EPS */
    /* budgets, in double, updated by successful calls only */
    double added;                 /* mass added by ref3_add_mass3d, cumulative */
    double outflow[6];            /* net mass out through each LBM_FACE_OUTFLOW face, cumulative */
    double wall_force[3];         /* force of the fluid on the solid cells and face walls, last step */
    long steps;                   /* successful steps */
    int cur;                      /* which of the two population sets holds the state (kept by
                                     the calls; not for the host to set) */
} ref3_grid3d;

/* ---- sizes, defaults, attach -------------------------------------------------------------- */

/* nx ny nz, or 0 when a size is not positive or the grid is too large to index with a
   long cell number and to size in bytes (the 38 population arrays) */
LBM_FN size_t ref3_cells3d(int nx, int ny, int nz) {
    size_t n;
    if (nx <= 0 || ny <= 0 || nz <= 0) return 0;
    if ((size_t)nx > ((size_t)-1) / 4096 / (size_t)ny) return 0;
    n = (size_t)nx * (size_t)ny;
    if (n > ((size_t)-1) / 4096 / sizeof(lbm_real) / (size_t)nz) return 0;
    n *= (size_t)nz;
    return n <= (size_t)LONG_MAX ? n : 0;
}

LBM_FN size_t ref3__stride3d(size_t n) { return lbm__round_up(n * sizeof(lbm_real)) + REF3__PAD3; }

/* Bytes of the work block of an nx x ny x nz grid (THE 3D GAS): two sets of 19
   population arrays and a byte per row of x. 0 for an invalid size (ref3_cells3d). */
LBM_FN size_t ref3_work_bytes3d(int nx, int ny, int nz) {
    size_t n = ref3_cells3d(nx, ny, nz);
    if (n == 0) return 0;
    return 2 * REF3__Q3 * ref3__stride3d(n) + lbm__round_up((size_t)ny * (size_t)nz);
}

/* No spheres (n = 0, every array NULL). */

/* Cleared (no cells, no work block, no spheres, budgets 0), then: BGK, tau = 1,
   Lambda = 1/4, rho_wall = 1, every face periodic. */
LBM_FN ref3_grid3d ref3_default_grid3d(void) {
    ref3_grid3d g;
    memset(&g, 0, sizeof g);
    g.collision = LBM_BGK;
    g.tau = 1;
    g.magic = (lbm_real)0.25;
    g.rho_wall = 1;
    return g;
}

/* Sets nx, ny, nz and type (NULL: all fluid; ref3_psm_map3d writes it, so give the same
   array there) after checking g->work and g->work_bytes; no populations set yet
   (lbm_init_*3d). Nothing is written on failure: LBM_ERR_INVALID_ARGUMENT for a NULL g,
   a bad size or a block not aligned to a double, LBM_ERR_WORK_SIZE for a missing or
   short block. */
LBM_FN int ref3_attach3d(ref3_grid3d *g, int nx, int ny, int nz, const unsigned char *type) {
    size_t need = ref3_work_bytes3d(nx, ny, nz);
    if (!g || need == 0) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    g->type = type;
    g->cur = 0;
    return LBM_OK;
}

LBM_FN int ref3__check_views3d(const ref3_grid3d *g) {
    size_t need;
    if (!g) return LBM_ERR_INVALID_ARGUMENT;
    need = ref3_work_bytes3d(g->nx, g->ny, g->nz);
    if (need == 0 || (g->cur != 0 && g->cur != 1)) return LBM_ERR_INVALID_ARGUMENT;
    if (!g->work || g->work_bytes < need) return LBM_ERR_WORK_SIZE;
    if ((uintptr_t)g->work % sizeof(double) != 0) return LBM_ERR_INVALID_ARGUMENT;
    return LBM_OK;
}

/* population array i of set k (0, 1) */
LBM_FN lbm_real *ref3__pop3d(const ref3_grid3d *g, int k, int i) {
    size_t n = ref3_cells3d(g->nx, g->ny, g->nz);
    return (lbm_real *)(void *)((char *)g->work + ((size_t)k * REF3__Q3 + (size_t)i) * ref3__stride3d(n));
}
LBM_FN unsigned char *ref3__rows3d(const ref3_grid3d *g) {
    size_t n = ref3_cells3d(g->nx, g->ny, g->nz);
    return (unsigned char *)g->work + 2 * REF3__Q3 * ref3__stride3d(n);
}
LBM_FN int ref3__type3d(const ref3_grid3d *g, size_t c) { return g->type ? (int)g->type[c] : LBM_FLUID; }
LBM_FN int ref3__fluidlike3d(int t) { return t == LBM_FLUID || t == LBM_PARTIAL; }

/* ---- the lattice D3Q19 --------------------------------------------------------------------- */

/* c_i + 1 in two bits per direction; -i: the odd directions pair with the next one */
LBM_FN int ref3_cx3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x1548889549u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int ref3_cy3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x895609495u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int ref3_cz3d(int i) { return (unsigned)i < 19u ? (int)(((uint64_t)0x20a0954955u >> (2 * i)) & 3u) - 1 : 0; }
LBM_FN int ref3_opposite3d(int i) { return (unsigned)i < 19u && i > 0 ? (i & 1 ? i + 1 : i - 1) : 0; }
LBM_FN lbm_real ref3_weight3d(int i) {
    return i == 0 ? (lbm_real)(1.0 / 3.0) : i <= 6 ? (lbm_real)(1.0 / 18.0) : (lbm_real)(1.0 / 36.0);
}

/* the 18 moving directions in pairs (i, i + 1 = -i): c_i.a written as an expression of
   the components of a (AX, AY, AZ), so that no product by 0 or 1 is computed */
#define REF3__D3Q19_PAIRS(P, AX, AY, AZ)                                                     \
    P(1, AX, (lbm_real)(1.0 / 18.0)) P(3, AY, (lbm_real)(1.0 / 18.0))                      \
    P(5, AZ, (lbm_real)(1.0 / 18.0)) P(7, AX + AY, (lbm_real)(1.0 / 36.0))                 \
    P(9, AX - AY, (lbm_real)(1.0 / 36.0)) P(11, AX + AZ, (lbm_real)(1.0 / 36.0))           \
    P(13, AX - AZ, (lbm_real)(1.0 / 36.0)) P(15, AY + AZ, (lbm_real)(1.0 / 36.0))          \
    P(17, AY - AZ, (lbm_real)(1.0 / 36.0))

#define REF3__EQ3(i, CU, W)                                                                   \
    {                                                                                        \
        lbm_real cu_ = CU;                                                                   \
        feq[i] = (W) * rho * (1 + 3 * cu_ + (lbm_real)4.5 * cu_ * cu_ - usq);                \
        feq[i + 1] = (W) * rho * (1 - 3 * cu_ + (lbm_real)4.5 * cu_ * cu_ - usq);            \
    }
/* f_i^eq(rho, u) of the 19 directions into feq[0..18] */
LBM_FN void ref3_equilibrium3d(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz, lbm_real *feq) {
    const lbm_real usq = (lbm_real)1.5 * (ux * ux + uy * uy + uz * uz);
    feq[0] = (lbm_real)(1.0 / 3.0) * rho * (1 - usq);
    REF3__D3Q19_PAIRS(REF3__EQ3, ux, uy, uz)
}
#undef REF3__EQ3

/* ---- the collision ------------------------------------------------------------------------- */

typedef struct ref3__coll3d {
    lbm_real wp, wm, ap, am;      /* omega+, omega-, 1 - omega+/2, 1 - omega-/2 */
    lbm_real fx, fy, fz;          /* body force */
} ref3__coll3d;

LBM_FN ref3__coll3d ref3__coll3d_make(const ref3_grid3d *g) {
    ref3__coll3d k;
    double wp = 1.0 / (double)g->tau, wm = wp;
    if (g->collision == LBM_TRT) wm = 1.0 / ((double)g->magic / ((double)g->tau - 0.5) + 0.5);
    k.wp = (lbm_real)wp;
    k.wm = (lbm_real)wm;
    k.ap = (lbm_real)(1 - 0.5 * wp);
    k.am = (lbm_real)(1 - 0.5 * wm);
    k.fx = g->force[0];
    k.fy = g->force[1];
    k.fz = g->force[2];
    return k;
}

/* one pair (i, i + 1) of the TRT collision with Guo's force (the doc block's equations,
   split into even and odd parts); the rest population takes minus the sum of the others'
   changes, so that the collision conserves mass without the bias of rounded weights */
#define REF3__COLL3(i, CU, W)                                                                 \
    {                                                                                        \
        lbm_real cu_ = CU, cf_ = cfx_;                                                       \
        lbm_real eqp_ = (W) * rho_ * (1 + (lbm_real)4.5 * cu_ * cu_ - u15_);                 \
        lbm_real eqm_ = (W) * rho_ * 3 * cu_;                                                \
        lbm_real dp_ = k->ap * ((W) * (9 * cu_ * cf_ - 3 * uf_)) - k->wp * ((lbm_real)0.5 * (f[i] + f[i + 1]) - eqp_); \
        lbm_real dm_ = k->am * ((W) * 3 * cf_) - k->wm * ((lbm_real)0.5 * (f[i] - f[i + 1]) - eqm_); \
        f[i] += dp_ + dm_;                                                                   \
        f[i + 1] += dp_ - dm_;                                                               \
        dsum_ += dp_;                                                                        \
    }
/* c_i.F of pair i, the same expressions as c_i.u */
#define REF3__CF3_1 k->fx
#define REF3__CF3_3 k->fy
#define REF3__CF3_5 k->fz
#define REF3__CF3_7 (k->fx + k->fy)
#define REF3__CF3_9 (k->fx - k->fy)
#define REF3__CF3_11 (k->fx + k->fz)
#define REF3__CF3_13 (k->fx - k->fz)
#define REF3__CF3_15 (k->fy + k->fz)
#define REF3__CF3_17 (k->fy - k->fz)
#define REF3__COLL3_P(i, CU, W) REF3__COLL3_Q(i, CU, W, REF3__CF3_##i)
#define REF3__COLL3_Q(i, CU, W, CF)                                                           \
    {                                                                                        \
        const lbm_real cfx_ = CF;                                                            \
        REF3__COLL3(i, CU, W)                                                                 \
    }

/* f[0..18] (gathered, pre-collision; an array or a local the kernel keeps in registers)
   collided in place, k a pointer to the ref3__coll3d; sets rho_out and the velocity
   (j + F/2)/rho in ux_out, uy_out, uz_out (lvalues) */
#define REF3__COLLIDE3(k, f, rho_out, ux_out, uy_out, uz_out)                                \
    do {                                                                                     \
        lbm_real rho_, jx_, jy_, jz_, inv_, ux_, uy_, uz_, u15_, uf_, dsum_ = 0;             \
        rho_ = f[0] + f[1] + f[2] + f[3] + f[4] + f[5] + f[6] + f[7] + f[8] + f[9] + f[10] +  \
               f[11] + f[12] + f[13] + f[14] + f[15] + f[16] + f[17] + f[18];                \
        jx_ = (f[1] - f[2]) + (f[7] - f[8]) + (f[9] - f[10]) + (f[11] - f[12]) + (f[13] - f[14]); \
        jy_ = (f[3] - f[4]) + (f[7] - f[8]) - (f[9] - f[10]) + (f[15] - f[16]) + (f[17] - f[18]); \
        jz_ = (f[5] - f[6]) + (f[11] - f[12]) - (f[13] - f[14]) + (f[15] - f[16]) - (f[17] - f[18]); \
        inv_ = 1 / rho_;                                                                     \
        ux_ = (jx_ + (lbm_real)0.5 * k->fx) * inv_;                                          \
        uy_ = (jy_ + (lbm_real)0.5 * k->fy) * inv_;                                          \
        uz_ = (jz_ + (lbm_real)0.5 * k->fz) * inv_;                                          \
        u15_ = (lbm_real)1.5 * (ux_ * ux_ + uy_ * uy_ + uz_ * uz_);                          \
        uf_ = ux_ * k->fx + uy_ * k->fy + uz_ * k->fz;                                       \
        REF3__D3Q19_PAIRS(REF3__COLL3_P, ux_, uy_, uz_)                                        \
        f[0] -= 2 * dsum_;                                                                   \
        rho_out = rho_;                                                                      \
        ux_out = ux_;                                                                        \
        uy_out = uy_;                                                                        \
        uz_out = uz_;                                                                        \
    } while (0)

/* the same as a function: *rho_out the density, u[0..2] the velocity */
LBM_FN void ref3__collide3d(const ref3__coll3d *k, lbm_real *f, lbm_real *rho_out, lbm_real *u) {
    REF3__COLLIDE3(k, f, *rho_out, u[0], u[1], u[2]);
}

/* ---- the 3D state: init, populations ------------------------------------------------------- */

LBM_FN int ref3__init_status3d(lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz, lbm_real *feq) {
    double r = 0;
    int i;
    if (!lbm__finite_r(rho) || !lbm__finite_r(ux) || !lbm__finite_r(uy) || !lbm__finite_r(uz))
        return LBM_ERR_NON_FINITE;
    if (!(rho > 0)) return LBM_ERR_INVALID_ARGUMENT;
    ref3_equilibrium3d(rho, ux, uy, uz, feq);
    for (i = 0; i < REF3__Q3; ++i) r += (double)feq[i];
    if (!lbm__finite(r)) return LBM_ERR_NON_FINITE;
    return r > 0 ? LBM_OK : LBM_ERR_INVALID_ARGUMENT;
}

/* f = f^eq(rho, u) in every cell (solid ones too, so that a cell a host turns fluid
   starts at rest density). rho > 0 and finite, else LBM_ERR_INVALID_ARGUMENT /
   LBM_ERR_NON_FINITE with nothing written. */
LBM_FN int ref3_init_uniform3d(ref3_grid3d *g, lbm_real rho, lbm_real ux, lbm_real uy, lbm_real uz) {
    lbm_real feq[REF3__Q3];
    size_t n, c;
    int st = ref3__check_views3d(g), i;
    if (st) return st;
    st = ref3__init_status3d(rho, ux, uy, uz, feq);
    if (st) return st;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (i = 0; i < REF3__Q3; ++i) {
        lbm_real *p = ref3__pop3d(g, g->cur, i);
        for (c = 0; c < n; ++c) p[c] = feq[i];
    }
    return LBM_OK;
}

/* The same with rho, ux, uy, uz per cell (the velocities may be NULL: 0), every cell's
   values checked before anything is written. */
LBM_FN int ref3_init_equilibrium3d(ref3_grid3d *g, const lbm_real *rho, const lbm_real *ux, const lbm_real *uy,
                                  const lbm_real *uz) {
    lbm_real feq[REF3__Q3];
    size_t n, c;
    int st = ref3__check_views3d(g), i;
    if (st) return st;
    if (!rho) return LBM_ERR_INVALID_ARGUMENT;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        st = ref3__init_status3d(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, uz ? uz[c] : 0, feq);
        if (st) return st;
    }
    for (c = 0; c < n; ++c) {
        ref3_equilibrium3d(rho[c], ux ? ux[c] : 0, uy ? uy[c] : 0, uz ? uz[c] : 0, feq);
        for (i = 0; i < REF3__Q3; ++i) ref3__pop3d(g, g->cur, i)[c] = feq[i];
    }
    return LBM_OK;
}

/* The 19 post-collision populations of cell c into f (ref3_populations3d) or from f
   (ref3_set_populations3d, taken as they are: ref3_check3d finds a bad value, the next step
   refuses it). LBM_ERR_INVALID_ARGUMENT for a cell out of range or a NULL f. */
LBM_FN int ref3_populations3d(const ref3_grid3d *g, long c, lbm_real *f) {
    int i, st = ref3__check_views3d(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= ref3_cells3d(g->nx, g->ny, g->nz)) return LBM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < REF3__Q3; ++i) f[i] = ref3__pop3d(g, g->cur, i)[c];
    return LBM_OK;
}
LBM_FN int ref3_set_populations3d(ref3_grid3d *g, long c, const lbm_real *f) {
    int i, st = ref3__check_views3d(g);
    if (st) return st;
    if (!f || c < 0 || (size_t)c >= ref3_cells3d(g->nx, g->ny, g->nz)) return LBM_ERR_INVALID_ARGUMENT;
    for (i = 0; i < REF3__Q3; ++i) ref3__pop3d(g, g->cur, i)[c] = f[i];
    return LBM_OK;
}

/* ---- checks -------------------------------------------------------------------------------- */

/* parameters, faces and spheres: what the step checks before it sweeps */
LBM_FN int ref3__check_params3d(const ref3_grid3d *g) {
    int a, k;
    if (!lbm__finite_r(g->tau) || !(g->tau > (lbm_real)0.5)) return LBM_ERR_BAD_TAU;
    if (g->collision != LBM_BGK && g->collision != LBM_TRT) return LBM_ERR_INVALID_ARGUMENT;
    if (g->psm_weight != LBM_PSM_B_TAU && g->psm_weight != LBM_PSM_B_EPS) return LBM_ERR_INVALID_ARGUMENT;
    if (g->collision == LBM_TRT && (!lbm__finite_r(g->magic) || !(g->magic > 0))) return LBM_ERR_BAD_TAU;
    for (a = 0; a < 3; ++a) {
        if (!lbm__finite_r(g->force[a])) return LBM_ERR_NON_FINITE;
        /* a lattice force of 1 or more changes the velocity by the lattice speed in one step:
           no stable state, and its rounding in the collision can break the mass budget */
        if (!(fabs((double)g->force[a]) < 1)) return LBM_ERR_INVALID_ARGUMENT;
    }
    if (!lbm__finite_r(g->rho_wall)) return LBM_ERR_NON_FINITE;
    if (!(g->rho_wall > 0)) return LBM_ERR_INVALID_ARGUMENT;
    for (k = 0; k < 6; ++k) {
        const lbm_face3d *f = &g->face[k];
        if (f->kind != LBM_FACE_PERIODIC && f->kind != LBM_FACE_WALL && f->kind != LBM_FACE_OUTFLOW) return LBM_ERR_BAD_EDGE;
        if (f->kind == LBM_FACE_OUTFLOW && (k < 2 ? g->nx : k < 4 ? g->ny : g->nz) < 2) return LBM_ERR_BAD_EDGE;
        if ((f->kind == LBM_FACE_PERIODIC) != (g->face[k ^ 1].kind == LBM_FACE_PERIODIC)) return LBM_ERR_BAD_EDGE;
        for (a = 0; a < 3; ++a)
            if (!lbm__finite_r(f->u[a])) return LBM_ERR_BAD_EDGE;
    }
    if (g->spheres) {
        const lbm_spheres3d *s = g->spheres;
        int q;
        if (!g->psm_frac || !g->psm_owner || s->n < 0) return LBM_ERR_INVALID_ARGUMENT;
        if (s->n > 0 && (!s->x || !s->y || !s->z || !s->fx || !s->fy || !s->fz || !s->tx || !s->ty || !s->tz))
            return LBM_ERR_INVALID_ARGUMENT;
        for (q = 0; q < s->n; ++q) {
            double v = (double)s->x[q] + (double)s->y[q] + (double)s->z[q];
            if (s->vx) v += (double)s->vx[q];
            if (s->vy) v += (double)s->vy[q];
            if (s->vz) v += (double)s->vz[q];
            if (s->wx) v += (double)s->wx[q];
            if (s->wy) v += (double)s->wy[q];
            if (s->wz) v += (double)s->wz[q];
            if (!lbm__finite(v)) return LBM_ERR_NON_FINITE;
        }
    }
    return LBM_OK;
}

/* cell c's type and what it needs (partial cells: a sphere and a fraction in [0, 1]) */
LBM_FN int ref3__check_type3d(const ref3_grid3d *g, size_t c) {
    int t = ref3__type3d(g, c);
    if (t == LBM_FLUID || t == LBM_SOLID) return LBM_OK;
    if (t != LBM_PARTIAL) return LBM_ERR_BAD_CELL_TYPE;
    if (!g->spheres || !g->psm_frac || !g->psm_owner) return LBM_ERR_BAD_CELL_TYPE;
    if (g->psm_owner[c] < 0 || g->psm_owner[c] >= g->spheres->n) return LBM_ERR_BAD_CELL_TYPE;
    if (!((double)g->psm_frac[c] >= 0 && (double)g->psm_frac[c] <= 1)) return LBM_ERR_BAD_CELL_TYPE;
    return LBM_OK;
}

/* Full validation, one pass over the grid: the work block, parameters, faces, spheres,
   every cell's type (LBM_FLUID, LBM_SOLID, LBM_PARTIAL with its sphere and fraction) and
   the finite populations of the fluid-like cells. *where (may be NULL): the offending
   cell, -1 when the fault is not at a cell. */
LBM_FN int ref3_check3d(const ref3_grid3d *g, long *where) {
    size_t n, c;
    int st, i;
    if (where) *where = -1;
    st = ref3__check_views3d(g);
    if (st) return st;
    st = ref3__check_params3d(g);
    if (st) return st;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        st = ref3__check_type3d(g, c);
        if (!st && ref3__fluidlike3d(ref3__type3d(g, c)))
            for (i = 0; i < REF3__Q3; ++i)
                if (!lbm__finite_r(ref3__pop3d(g, g->cur, i)[c])) st = LBM_ERR_NON_FINITE;
        if (st) {
            if (where) *where = (long)c;
            return st;
        }
    }
    return LBM_OK;
}

/* ---- the step ------------------------------------------------------------------------------ */

typedef struct ref3__sweep3d {
    const ref3_grid3d *g;
    ref3__coll3d k;
    const lbm_real *src[REF3__Q3];
    lbm_real *dst[REF3__Q3];
    int per[3];
    double tm;                    /* tau - 1/2 */
} ref3__sweep3d;

/* Pull of cell (x, y, z): f_i from x - c_i, or bounced back from the cell's own -i where
   x - c_i is not fluid-like or lies beyond a wall face (plus the moving wall's
   6 w_i rho_w c_i.u_w), or, beyond an outflow face, the f_i that the neighbour x - n (n
   the face's outer normal) pulls, f_i*(x - n - c_i) (bounced back where that cell is not
   fluid-like or lies beyond another face). acc (may be NULL): acc[0..2] gain the
   momentum each bounce gives the wall, acc[3 + face] the mass each outflow face lets
   out (what leaves, f_-i*(x), minus what comes in, f_i). */
LBM_FN void ref3__gather3d(const ref3__sweep3d *w, int x, int y, int z, lbm_real *f, double *acc) {
    const ref3_grid3d *g = w->g;
    size_t c = (size_t)x + (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int i;
    f[0] = w->src[0][c];
    for (i = 1; i < REF3__Q3; ++i) {
        int cx = ref3_cx3d(i), cy = ref3_cy3d(i), cz = ref3_cz3d(i), s[3], n[3], a, face = -1, out = 0, kind;
        lbm_real back = w->src[ref3_opposite3d(i)][c];
        s[0] = x - cx;
        s[1] = y - cy;
        s[2] = z - cz;
        n[0] = g->nx;
        n[1] = g->ny;
        n[2] = g->nz;
        for (a = 0; a < 3; ++a) {
            if (s[a] >= 0 && s[a] < n[a]) continue;
            if (w->per[a]) s[a] += s[a] < 0 ? n[a] : -n[a];
            else if (face < 0) face = 2 * a + (s[a] >= n[a]);
            else out = 1; /* beyond a second face */
        }
        kind = face < 0 ? LBM_FACE_PERIODIC : g->face[face].kind;
        if (kind == LBM_FACE_OUTFLOW && !out) {
            size_t sc;
            s[face / 2] = face / 2 == 0 ? x : face / 2 == 1 ? y : z; /* x - n - c_i */
            sc = (size_t)s[0] + (size_t)g->nx * ((size_t)s[1] + (size_t)g->ny * (size_t)s[2]);
            f[i] = ref3__fluidlike3d(ref3__type3d(g, sc)) ? w->src[i][sc] : back;
            if (acc) acc[3 + face] += (double)back - (double)f[i];
            continue;
        }
        if (face < 0) {
            size_t sc = (size_t)s[0] + (size_t)g->nx * ((size_t)s[1] + (size_t)g->ny * (size_t)s[2]);
            if (ref3__fluidlike3d(ref3__type3d(g, sc))) {
                f[i] = w->src[i][sc];
                continue;
            }
            f[i] = back;
        } else if (kind == LBM_FACE_OUTFLOW) {
            f[i] = back; /* beyond two faces, one of them open: bounced back */
        } else {
            const lbm_real *u = g->face[face].u;
            f[i] = back + 6 * ref3_weight3d(i) * g->rho_wall * ((lbm_real)cx * u[0] + (lbm_real)cy * u[1] + (lbm_real)cz * u[2]);
        }
        if (acc) {
            double m = (double)back + (double)f[i];
            acc[0] -= cx * m;
            acc[1] -= cy * m;
            acc[2] -= cz * m;
        }
    }
}

/* the surface velocity u_s of sphere q at the centre of cell (x, y, z) and the arm r */
LBM_FN void ref3__sphere_u3d(const ref3_grid3d *g, int q, int x, int y, int z, double *r, double *us) {
    const lbm_spheres3d *s = g->spheres;
    double w[3];
    r[0] = x - (double)s->x[q];
    r[1] = y - (double)s->y[q];
    r[2] = z - (double)s->z[q];
    if (g->face[0].kind == LBM_FACE_PERIODIC) r[0] = lbm__nearest(r[0], g->nx);
    if (g->face[2].kind == LBM_FACE_PERIODIC) r[1] = lbm__nearest(r[1], g->ny);
    if (g->face[4].kind == LBM_FACE_PERIODIC) r[2] = lbm__nearest(r[2], g->nz);
    w[0] = s->wx ? (double)s->wx[q] : 0;
    w[1] = s->wy ? (double)s->wy[q] : 0;
    w[2] = s->wz ? (double)s->wz[q] : 0;
    us[0] = (s->vx ? (double)s->vx[q] : 0) + w[1] * r[2] - w[2] * r[1];
    us[1] = (s->vy ? (double)s->vy[q] : 0) + w[2] * r[0] - w[0] * r[2];
    us[2] = (s->vz ? (double)s->vz[q] : 0) + w[0] * r[1] - w[1] * r[0];
}

/* The partially saturated collision of cell c = (x, y, z), f gathered: f_i <- f_i +
   (1 - B) (collision) + B Omega_i^s; when F is not NULL, the force the cell puts on its
   sphere, -B sum_i Omega_i^s c_i, and its arm. */
LBM_FN void ref3__psm3d(const ref3__sweep3d *w, int x, int y, int z, size_t c, lbm_real *f, lbm_real *rho,
                       double *F, double *arm) {
    const ref3_grid3d *g = w->g;
    lbm_real fc[REF3__Q3], feq[REF3__Q3], feqs[REF3__Q3], u[3];
    double eps = (double)g->psm_frac[c], B, us[3], r[3], fx = 0, fy = 0, fz = 0;
    int i, q = g->psm_owner[c];
    B = g->psm_weight == LBM_PSM_B_EPS ? eps : eps * w->tm / ((1 - eps) + w->tm);
    for (i = 0; i < REF3__Q3; ++i) fc[i] = f[i];
    ref3__collide3d(&w->k, fc, rho, u);
    ref3__sphere_u3d(g, q, x, y, z, r, us);
    ref3_equilibrium3d(*rho, u[0], u[1], u[2], feq);
    ref3_equilibrium3d(*rho, (lbm_real)us[0], (lbm_real)us[1], (lbm_real)us[2], feqs);
    for (i = 0; i < REF3__Q3; ++i) {
        int o = ref3_opposite3d(i);
        double bo = B * ((double)f[o] - (double)feq[o] + (double)feqs[i] - (double)f[i]);
        fx -= bo * ref3_cx3d(i);
        fy -= bo * ref3_cy3d(i);
        fz -= bo * ref3_cz3d(i);
        fc[i] = (lbm_real)((double)f[i] + (1 - B) * ((double)fc[i] - (double)f[i]) + bo);
    }
    for (i = 0; i < REF3__Q3; ++i) f[i] = fc[i];
    if (F) {
        F[0] = fx;
        F[1] = fy;
        F[2] = fz;
        arm[0] = r[0];
        arm[1] = r[1];
        arm[2] = r[2];
    }
}

/* one cell by the general path: gathered, collided, its new populations tested and
   written; solid cells keep theirs */
LBM_FN int ref3__cell3d(const ref3__sweep3d *w, int x, int y, int z, double *wf) {
    const ref3_grid3d *g = w->g;
    size_t c = (size_t)x + (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int t = ref3__type3d(g, c), i;
    lbm_real f[REF3__Q3], rho, u[3], sum = 0;
    if (!ref3__fluidlike3d(t)) {
        for (i = 0; i < REF3__Q3; ++i) w->dst[i][c] = w->src[i][c];
        return LBM_OK;
    }
    ref3__gather3d(w, x, y, z, f, wf);
    if (t == LBM_PARTIAL) ref3__psm3d(w, x, y, z, c, f, &rho, NULL, NULL);
    else ref3__collide3d(&w->k, f, &rho, u);
    for (i = 0; i < REF3__Q3; ++i) {
        sum += f[i];
        w->dst[i][c] = f[i];
    }
    if (!(rho > 0)) return LBM_ERR_UNSTABLE;
    return lbm__finite_r(sum) ? LBM_OK : LBM_ERR_NON_FINITE;
}

/* The fast kernel: N cells of plain fluid whose 18 neighbours are plain fluid inside the
   grid, one pointer per population (sources already shifted by -c_i), restrict, so that
   the loop over the cells vectorises; lo[] and nf[] per lane: the smallest density and
   0 or NaN (f_0 - f_0 of the new rest population, which carries every other change). */
#define REF3__LANES3 8
#define REF3__S19 const lbm_real *REF3__RESTRICT s0, const lbm_real *REF3__RESTRICT s1,          \
    const lbm_real *REF3__RESTRICT s2, const lbm_real *REF3__RESTRICT s3, const lbm_real *REF3__RESTRICT s4, \
    const lbm_real *REF3__RESTRICT s5, const lbm_real *REF3__RESTRICT s6, const lbm_real *REF3__RESTRICT s7, \
    const lbm_real *REF3__RESTRICT s8, const lbm_real *REF3__RESTRICT s9, const lbm_real *REF3__RESTRICT s10, \
    const lbm_real *REF3__RESTRICT s11, const lbm_real *REF3__RESTRICT s12, const lbm_real *REF3__RESTRICT s13, \
    const lbm_real *REF3__RESTRICT s14, const lbm_real *REF3__RESTRICT s15, const lbm_real *REF3__RESTRICT s16, \
    const lbm_real *REF3__RESTRICT s17, const lbm_real *REF3__RESTRICT s18
#define REF3__D19 lbm_real *REF3__RESTRICT d0, lbm_real *REF3__RESTRICT d1, lbm_real *REF3__RESTRICT d2,  \
    lbm_real *REF3__RESTRICT d3, lbm_real *REF3__RESTRICT d4, lbm_real *REF3__RESTRICT d5,                \
    lbm_real *REF3__RESTRICT d6, lbm_real *REF3__RESTRICT d7, lbm_real *REF3__RESTRICT d8,                \
    lbm_real *REF3__RESTRICT d9, lbm_real *REF3__RESTRICT d10, lbm_real *REF3__RESTRICT d11,              \
    lbm_real *REF3__RESTRICT d12, lbm_real *REF3__RESTRICT d13, lbm_real *REF3__RESTRICT d14,             \
    lbm_real *REF3__RESTRICT d15, lbm_real *REF3__RESTRICT d16, lbm_real *REF3__RESTRICT d17,             \
    lbm_real *REF3__RESTRICT d18
#define REF3__R19(S) S(0) S(1) S(2) S(3) S(4) S(5) S(6) S(7) S(8) S(9) S(10) S(11) S(12) S(13) S(14) S(15) S(16) S(17) S(18)
#define REF3__LD3(i) f[i] = s##i[j];
#define REF3__ST3(i) d##i[j] = f[i];
#define REF3__RUN3_BODY(N)                                                                    \
    int j;                                                                                   \
    for (j = 0; j < (N); ++j) {                                                              \
        lbm_real f[REF3__Q3], rho, ux, uy, uz;                                                \
        REF3__R19(REF3__LD3)                                                                   \
        REF3__COLLIDE3(k, f, rho, ux, uy, uz);                                                \
        (void)ux;                                                                            \
        (void)uy;                                                                            \
        (void)uz;                                                                            \
        REF3__R19(REF3__ST3)                                                                   \
        lo[j] = rho < lo[j] ? rho : lo[j];                                                   \
        nf[j] += f[0] - f[0];                                                                \
    }
LBM_FN void ref3__run3d_block(const ref3__coll3d *REF3__RESTRICT k, REF3__S19, REF3__D19, lbm_real *REF3__RESTRICT lo,
                             lbm_real *REF3__RESTRICT nf) {
    REF3__RUN3_BODY(REF3__LANES3)
}
LBM_FN void ref3__run3d_n(const ref3__coll3d *REF3__RESTRICT k, REF3__S19, REF3__D19, lbm_real *REF3__RESTRICT lo,
                         lbm_real *REF3__RESTRICT nf, int n) {
    REF3__RUN3_BODY(n)
}

/* the cells [xa, xb) of row (y, z) through the fast kernel, and its two end cells when x
   is periodic; a direction whose source row lies beyond a wall face at rest reads the
   cell's own opposite population (bounce-back), and its momentum goes to wf afterwards */
LBM_FN void ref3__run3d(const ref3__sweep3d *w, int y, int z, int xa, int xb, lbm_real *lo, lbm_real *nf, double *wf) {
    const ref3_grid3d *g = w->g;
    const lbm_real *sa[REF3__Q3];
    size_t base[REF3__Q3], rb = (size_t)g->nx * ((size_t)y + (size_t)g->ny * (size_t)z);
    int i, x, bb[REF3__Q3], any = 0;
    for (i = 0; i < REF3__Q3; ++i) {
        int sy = y - ref3_cy3d(i), sz = z - ref3_cz3d(i);
        bb[i] = ((sy < 0 || sy >= g->ny) && !w->per[1]) || ((sz < 0 || sz >= g->nz) && !w->per[2]);
        any |= bb[i];
        sy = sy < 0 ? sy + g->ny : sy >= g->ny ? sy - g->ny : sy;
        sz = sz < 0 ? sz + g->nz : sz >= g->nz ? sz - g->nz : sz;
        sa[i] = bb[i] ? w->src[ref3_opposite3d(i)] : w->src[i];
        base[i] = bb[i] ? rb : (size_t)g->nx * ((size_t)sy + (size_t)g->ny * (size_t)sz) - (size_t)(long)ref3_cx3d(i);
    }
#define REF3__SA3(i) sa[i] + (base[i] + (size_t)x),
#define REF3__DA3(i) w->dst[i] + (rb + (size_t)x),
    for (x = xa; x + REF3__LANES3 <= xb; x += REF3__LANES3)
        ref3__run3d_block(&w->k, REF3__R19(REF3__SA3) REF3__R19(REF3__DA3) lo, nf);
    if (x < xb) ref3__run3d_n(&w->k, REF3__R19(REF3__SA3) REF3__R19(REF3__DA3) lo, nf, xb - x);
    if (w->per[0]) { /* the two end cells of a periodic row, one at a time, sources wrapped */
        const lbm_real *sp[REF3__Q3];
        int e;
        for (e = 0; e < 2; ++e) {
            x = e ? g->nx - 1 : 0;
            for (i = 0; i < REF3__Q3; ++i) {
                int sx = x - ref3_cx3d(i);
                sx = sx < 0 ? sx + g->nx : sx >= g->nx ? sx - g->nx : sx;
                sp[i] = bb[i] ? sa[i] + (rb + (size_t)x) : sa[i] + (base[i] + (size_t)(long)ref3_cx3d(i) + (size_t)sx);
            }
#define REF3__SP3(i) sp[i],
            ref3__run3d_n(&w->k, REF3__R19(REF3__SP3) REF3__R19(REF3__DA3) lo, nf, 1);
#undef REF3__SP3
        }
        xa = 0;
        xb = g->nx;
    }
#undef REF3__SA3
#undef REF3__DA3
    if (any) /* the bounced links' momentum, -c_i 2 f_-i*(x) each, direction by direction */
        for (i = 1; i < REF3__Q3; ++i) {
            double m = 0;
            if (!bb[i]) continue;
            for (x = xa; x < xb; ++x) m += (double)sa[i][rb + (size_t)x];
            wf[0] -= 2 * ref3_cx3d(i) * m;
            wf[1] -= 2 * ref3_cy3d(i) * m;
            wf[2] -= 2 * ref3_cz3d(i) * m;
        }
}

/* Row flags: 1 where every cell of row (y, z) is plain fluid; the types checked on the way
   (LBM_ERR_BAD_CELL_TYPE, *where the cell) */
LBM_FN int ref3__scan3d(const ref3_grid3d *g, unsigned char *rows, long *where) {
    size_t nr = (size_t)g->ny * (size_t)g->nz, r, x;
    for (r = 0; r < nr; ++r) {
        unsigned char plain = 1;
        if (g->type) {
            const unsigned char *t = g->type + r * (size_t)g->nx;
            unsigned any = 0;
            for (x = 0; x < (size_t)g->nx; ++x) any |= t[x];
            plain = any == 0;
            if (!plain)
                for (x = 0; x < (size_t)g->nx; ++x)
                    if (t[x] != LBM_FLUID) {
                        int st = ref3__check_type3d(g, r * (size_t)g->nx + x);
                        if (st) {
                            *where = (long)(r * (size_t)g->nx + x);
                            return st;
                        }
                    }
        }
        rows[r] = plain;
    }
    return LBM_OK;
}

/* face k a wall at rest (the fast kernel bounces back from it by pointer alone) */
LBM_FN int ref3__rest_wall3d(const ref3_grid3d *g, int k) {
    const lbm_face3d *f = &g->face[k];
    return f->kind == LBM_FACE_WALL && f->u[0] == 0 && f->u[1] == 0 && f->u[2] == 0;
}

/* row (y, z) and its eight neighbour rows all plain, each inside the grid or beyond a
   wall face at rest */
LBM_FN int ref3__fast_row3d(const ref3__sweep3d *w, const unsigned char *rows, int y, int z) {
    const ref3_grid3d *g = w->g;
    int dy, dz;
    if (g->nx < 3) return 0;
    for (dz = -1; dz <= 1; ++dz)
        for (dy = -1; dy <= 1; ++dy) {
            int sy = y + dy, sz = z + dz, out = 0;
            if (sy < 0 || sy >= g->ny) {
                if (!w->per[1] && !ref3__rest_wall3d(g, sy < 0 ? 2 : 3)) return 0;
                out |= !w->per[1];
                sy = sy < 0 ? sy + g->ny : sy - g->ny;
            }
            if (sz < 0 || sz >= g->nz) {
                if (!w->per[2] && !ref3__rest_wall3d(g, sz < 0 ? 4 : 5)) return 0;
                out |= !w->per[2];
                sz = sz < 0 ? sz + g->nz : sz - g->nz;
            }
            if (!out && !rows[(size_t)sy + (size_t)g->ny * (size_t)sz]) return 0;
        }
    return 1;
}

/* the sphere forces and torques of a step that succeeded, from the state before it (the
   same arithmetic as the step's), summed over the cells in their order */
LBM_FN void ref3__sphere_forces3d(const ref3__sweep3d *w) {
    const ref3_grid3d *g = w->g;
    const lbm_spheres3d *s = g->spheres;
    int q, x, y, z;
    size_t c = 0;
    for (q = 0; q < s->n; ++q) s->fx[q] = s->fy[q] = s->fz[q] = s->tx[q] = s->ty[q] = s->tz[q] = 0;
    if (!g->type) return;
    for (z = 0; z < g->nz; ++z)
        for (y = 0; y < g->ny; ++y)
            for (x = 0; x < g->nx; ++x, ++c) {
                lbm_real f[REF3__Q3], rho;
                double F[3], r[3];
                if (g->type[c] != LBM_PARTIAL) continue;
                q = g->psm_owner[c];
                ref3__gather3d(w, x, y, z, f, NULL);
                ref3__psm3d(w, x, y, z, c, f, &rho, F, r);
                s->fx[q] += (lbm_real)F[0];
                s->fy[q] += (lbm_real)F[1];
                s->fz[q] += (lbm_real)F[2];
                s->tx[q] += (lbm_real)(r[1] * F[2] - r[2] * F[1]);
                s->ty[q] += (lbm_real)(r[2] * F[0] - r[0] * F[2]);
                s->tz[q] += (lbm_real)(r[0] * F[1] - r[1] * F[0]);
            }
}

/* One stream-and-collide step from one population set into the other (THE 3D GAS):
   plain-fluid rows through the fast kernel, the rest cell by cell. Fails with nothing
   changed (the state, the budgets, steps, the spheres' forces): LBM_ERR_BAD_TAU,
   INVALID_ARGUMENT, NON_FINITE, BAD_EDGE (parameters, faces, spheres), BAD_CELL_TYPE
   (a type or a partial cell's sphere or fraction), UNSTABLE (a density <= 0),
   NON_FINITE (a new population or the wall force), CAPACITY (steps at LONG_MAX). */
LBM_FN int ref3_step3d(ref3_grid3d *g) {
    ref3__sweep3d w;
    unsigned char *rows;
    lbm_real lo[REF3__LANES3], nf[REF3__LANES3];
    double wf[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}; /* wall force, then each face's outflow */
    long where = -1;
    int st = ref3__check_views3d(g), i, y, z, bad = LBM_OK;
    if (st) return st;
    st = ref3__check_params3d(g);
    if (st) return st;
    if (g->steps == LONG_MAX) return LBM_ERR_CAPACITY;
    rows = ref3__rows3d(g);
    st = ref3__scan3d(g, rows, &where);
    if (st) return st;
    w.g = g;
    w.k = ref3__coll3d_make(g);
    w.tm = (double)g->tau - 0.5;
    for (i = 0; i < REF3__Q3; ++i) {
        w.src[i] = ref3__pop3d(g, g->cur, i);
        w.dst[i] = ref3__pop3d(g, 1 - g->cur, i);
    }
    for (i = 0; i < 3; ++i) w.per[i] = g->face[2 * i].kind == LBM_FACE_PERIODIC;
    for (i = 0; i < REF3__LANES3; ++i) {
        lo[i] = 1;
        nf[i] = 0;
    }
    for (z = 0; z < g->nz; ++z)
        for (y = 0; y < g->ny; ++y) {
            int x;
            if (ref3__fast_row3d(&w, rows, y, z)) {
                if (!w.per[0]) {
                    st = ref3__cell3d(&w, 0, y, z, wf);
                    if (st && !bad) bad = st;
                    st = ref3__cell3d(&w, g->nx - 1, y, z, wf);
                    if (st && !bad) bad = st;
                }
                ref3__run3d(&w, y, z, 1, g->nx - 1, lo, nf, wf);
            } else {
                for (x = 0; x < g->nx; ++x) {
                    st = ref3__cell3d(&w, x, y, z, wf);
                    if (st && !bad) bad = st;
                }
            }
        }
    for (i = 0; i < REF3__LANES3; ++i) {
        if (!(lo[i] > 0) && bad != LBM_ERR_UNSTABLE) bad = LBM_ERR_UNSTABLE;
        if (nf[i] != 0 && !bad) bad = LBM_ERR_NON_FINITE;
    }
    if (bad) return bad;
    for (i = 0; i < 9; ++i)
        if (!lbm__finite(wf[i]) || (i >= 3 && !lbm__finite(g->outflow[i - 3] + wf[i]))) return LBM_ERR_NON_FINITE;
    if (g->spheres && g->spheres->n > 0) ref3__sphere_forces3d(&w);
    for (i = 0; i < 6; ++i) g->outflow[i] += wf[3 + i];
    g->wall_force[0] = wf[0];
    g->wall_force[1] = wf[1];
    g->wall_force[2] = wf[2];
    g->cur = 1 - g->cur;
    g->steps++;
    return LBM_OK;
}

/* ---- spheres: the partially saturated map ---------------------------------------------------- */

/* the fraction of the unit cube centred at offset (dx, dy, dz) from a sphere's centre that
   lies inside the sphere of radius R: 0 or 1 away from the surface, else from 8 x 8 x 8
   sub-cell centres */
LBM_FN double ref3__cube_fraction3d(double dx, double dy, double dz, double R) {
    double d[3], near = 0, far = 0, R2 = R * R;
    int a, b, k, cnt = 0;
    d[0] = dx;
    d[1] = dy;
    d[2] = dz;
    for (a = 0; a < 3; ++a) {
        double m = fabs(d[a]) - 0.5, M = fabs(d[a]) + 0.5;
        if (m > 0) near += m * m;
        far += M * M;
    }
    if (near >= R2) return 0;
    if (far <= R2) return 1;
    for (a = 0; a < 8; ++a) {
        double px = dx + (a + 0.5) / 8 - 0.5, hx = R2 - px * px;
        if (hx <= 0) continue;
        for (b = 0; b < 8; ++b) {
            double py = dy + (b + 0.5) / 8 - 0.5, hy = hx - py * py;
            if (hy <= 0) continue;
            for (k = 0; k < 8; ++k) {
                double pz = dz + (k + 0.5) / 8 - 0.5;
                cnt += pz * pz < hy;
            }
        }
    }
    return cnt / 512.0;
}

/* the spheres ref3_psm_map3d can map: arrays there, finite, radii >= 0 */
LBM_FN int ref3__spheres_ok3d(const lbm_spheres3d *s) {
    int q;
    if (!s || s->n < 0) return LBM_ERR_INVALID_ARGUMENT;
    if (s->n > 0 && (!s->x || !s->y || !s->z || !s->r)) return LBM_ERR_INVALID_ARGUMENT;
    for (q = 0; q < s->n; ++q) {
        if (!lbm__finite_r(s->x[q]) || !lbm__finite_r(s->y[q]) || !lbm__finite_r(s->z[q]) ||
            !lbm__finite_r(s->r[q]))
            return LBM_ERR_NON_FINITE;
        if (!(s->r[q] >= 0)) return LBM_ERR_INVALID_ARGUMENT;
    }
    return LBM_OK;
}

/* Spheres -> LBM_PARTIAL cells: every LBM_PARTIAL cell of type is set back to
   LBM_FLUID (frac 0, owner -1 everywhere), then each fluid cell a sphere covers in part
   or in full gets the covered fraction of its unit cube (ref3__cube_fraction3d; where two
   spheres meet a cell, the larger fraction and its sphere), type LBM_PARTIAL, and the
   grid takes type, frac, owner and s (g->type, g->psm_frac, g->psm_owner, g->spheres).
   Periodic axes wrap (nearest image), wall faces clip. Nothing is written on failure
   (INVALID_ARGUMENT: a NULL array or grid, a radius < 0; NON_FINITE; WORK_SIZE). */
LBM_FN int ref3_psm_map3d(ref3_grid3d *g, const lbm_spheres3d *s, unsigned char *type, lbm_real *frac, int *owner) {
    size_t n, c;
    int st = ref3__check_views3d(g), q;
    if (st) return st;
    if (!type || !frac || !owner) return LBM_ERR_INVALID_ARGUMENT;
    st = ref3__spheres_ok3d(s);
    if (st) return st;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (c = 0; c < n; ++c) {
        if (type[c] == LBM_PARTIAL) type[c] = LBM_FLUID;
        frac[c] = 0;
        owner[c] = -1;
    }
    for (q = 0; q < s->n; ++q) {
        double X[3], R = (double)s->r[q];
        int lo[3], hi[3], nn[3], per[3], a, i, j, k;
        X[0] = (double)s->x[q];
        X[1] = (double)s->y[q];
        X[2] = (double)s->z[q];
        nn[0] = g->nx;
        nn[1] = g->ny;
        nn[2] = g->nz;
        for (a = 0; a < 3; ++a) {
            per[a] = g->face[2 * a].kind == LBM_FACE_PERIODIC;
            if (per[a]) X[a] = lbm__wrap(X[a], nn[a]);
            if (!lbm__cell_range(X[a], R, nn[a], per[a], &lo[a], &hi[a])) { lo[a] = 1; hi[a] = 0; }
        }
        for (k = lo[2]; k <= hi[2]; ++k)
            for (j = lo[1]; j <= hi[1]; ++j)
                for (i = lo[0]; i <= hi[0]; ++i) {
                    int ci = ((i % nn[0]) + nn[0]) % nn[0], cj = ((j % nn[1]) + nn[1]) % nn[1],
                        ck = ((k % nn[2]) + nn[2]) % nn[2];
                    double e;
                    c = (size_t)ci + (size_t)nn[0] * ((size_t)cj + (size_t)nn[1] * (size_t)ck);
                    if (type[c] != LBM_FLUID && type[c] != LBM_PARTIAL) continue;
                    e = ref3__cube_fraction3d(i - X[0], j - X[1], k - X[2], R);
                    if (!(e > 0) || !(e > (double)frac[c])) continue;
                    type[c] = LBM_PARTIAL;
                    frac[c] = (lbm_real)e;
                    owner[c] = q;
                }
    }
    g->type = type;
    g->psm_frac = frac;
    g->psm_owner = owner;
    g->spheres = s;
    return LBM_OK;
}

/* ---- mass sources, moments, stats --------------------------------------------------------- */

/* n amounts dm[k] added at fluid-like cells cell[k] as the rest equilibrium w_i dm (f_0
   takes dm minus the other eighteen: the 19 increments sum to dm), to g->added. Every
   entry checked first: LBM_ERR_INVALID_ARGUMENT (NULL arrays, n < 0, a cell out of range
   or not fluid-like), LBM_ERR_NON_FINITE (an amount, or the budget), nothing written. */
LBM_FN int ref3_add_mass3d(ref3_grid3d *g, int n, const long *cell, const lbm_real *dm) {
    size_t nc;
    double sum = 0;
    int k, i, st = ref3__check_views3d(g);
    if (st) return st;
    if (n < 0 || (n > 0 && (!cell || !dm))) return LBM_ERR_INVALID_ARGUMENT;
    nc = ref3_cells3d(g->nx, g->ny, g->nz);
    for (k = 0; k < n; ++k) {
        if (cell[k] < 0 || (size_t)cell[k] >= nc || !ref3__fluidlike3d(ref3__type3d(g, (size_t)cell[k])))
            return LBM_ERR_INVALID_ARGUMENT;
        if (!lbm__finite_r(dm[k])) return LBM_ERR_NON_FINITE;
        sum += (double)dm[k];
    }
    if (!lbm__finite(g->added + sum)) return LBM_ERR_NON_FINITE;
    for (k = 0; k < n; ++k) {
        lbm_real rest = dm[k];
        size_t c = (size_t)cell[k];
        for (i = 1; i < REF3__Q3; ++i) {
            lbm_real a = ref3_weight3d(i) * dm[k];
            ref3__pop3d(g, g->cur, i)[c] += a;
            rest -= a;
        }
        ref3__pop3d(g, g->cur, 0)[c] += rest;
    }
    g->added += sum;
    return LBM_OK;
}

/* rho, ux, uy, uz per cell (any may be NULL). Fluid-like cells: rho = sum f, rho u =
   sum c f - F/2 (f post-collision); solid cells: 0. */
LBM_FN int ref3_moments3d(const ref3_grid3d *g, lbm_real *rho, lbm_real *ux, lbm_real *uy, lbm_real *uz) {
    const lbm_real *p[REF3__Q3];
    size_t n, c;
    int i, st = ref3__check_views3d(g);
    if (st) return st;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (i = 0; i < REF3__Q3; ++i) p[i] = ref3__pop3d(g, g->cur, i);
    for (c = 0; c < n; ++c) {
        lbm_real r = 0, j[3] = {0, 0, 0};
        if (ref3__fluidlike3d(ref3__type3d(g, c))) {
            for (i = 0; i < REF3__Q3; ++i) {
                r += p[i][c];
                j[0] += (lbm_real)ref3_cx3d(i) * p[i][c];
                j[1] += (lbm_real)ref3_cy3d(i) * p[i][c];
                j[2] += (lbm_real)ref3_cz3d(i) * p[i][c];
            }
            for (i = 0; i < 3; ++i) j[i] = (j[i] - (lbm_real)0.5 * g->force[i]) / r;
        }
        if (rho) rho[c] = r;
        if (ux) ux[c] = j[0];
        if (uy) uy[c] = j[1];
        if (uz) uz[c] = j[2];
    }
    return LBM_OK;
}

/* lbm_get_stats for a 3D grid: the mass (compensated sum over the fluid-like cells), the
   density range, max |u|, Mach, tau and nu. On failure *s is zeroed. */
LBM_FN int ref3_get_stats3d(const ref3_grid3d *g, lbm_stats *s) {
    const lbm_real *p[REF3__Q3];
    size_t n, c;
    int i, st = ref3__check_views3d(g);
    double u2max = 0, comp = 0;
    if (!s) return LBM_ERR_INVALID_ARGUMENT;
    s->mass = s->rho_min = s->rho_max = s->u_max = s->mach = s->tau = s->nu = 0;
    if (st) return st;
    s->rho_min = HUGE_VAL;
    s->rho_max = -HUGE_VAL;
    n = ref3_cells3d(g->nx, g->ny, g->nz);
    for (i = 0; i < REF3__Q3; ++i) p[i] = ref3__pop3d(g, g->cur, i);
    for (c = 0; c < n; ++c) {
        double r = 0, j[3] = {0, 0, 0}, u2 = 0;
        if (!ref3__fluidlike3d(ref3__type3d(g, c))) continue;
        for (i = 0; i < REF3__Q3; ++i) {
            double fi = (double)p[i][c];
            r += fi;
            j[0] += ref3_cx3d(i) * fi;
            j[1] += ref3_cy3d(i) * fi;
            j[2] += ref3_cz3d(i) * fi;
            lbm__sum_add(&s->mass, &comp, fi);
        }
        if (r < s->rho_min) s->rho_min = r;
        if (r > s->rho_max) s->rho_max = r;
        for (i = 0; i < 3; ++i) {
            double u = (j[i] - 0.5 * (double)g->force[i]) / r;
            u2 += u * u;
        }
        if (!(u2 <= u2max)) u2max = u2;
    }
    if (lbm__finite(s->mass)) s->mass += comp;
    s->u_max = sqrt(u2max);
    s->mach = s->u_max / sqrt(LBM_CS2);
    s->tau = (double)g->tau;
    s->nu = LBM_CS2 * ((double)g->tau - 0.5);
    return LBM_OK;
}

#undef REF3__RESTRICT
#undef REF3__Q3
#undef REF3__PAD3
#undef REF3__D3Q19_PAIRS
#undef REF3__COLL3
#undef REF3__COLL3_P
#undef REF3__COLL3_Q
#undef REF3__COLLIDE3
#undef REF3__LANES3
#undef REF3__S19
#undef REF3__D19
#undef REF3__R19
#undef REF3__LD3
#undef REF3__ST3
#undef REF3__RUN3_BODY
#endif /* LBM_REF3D_H */
