/* bench_sample.h - the bonded hexagonal sample between two plates that bench_dem.c
   and bench_scene.c step, built with library calls only (dem.h, coaldiff.h).

   THE SAMPLE: dem_hex_build's rows x cols hexagonal packing of equal disks (sealed
   sides), a bond on every touching pair (its links), two velocity-driven plates: the
   floor y = 0 moving up and the roof one radius above the top row moving down, each
   at plate_speed. Gas diffuses along the intact bonds (coaldiff.h, one link per bond,
   conductance D_p, cell measure dem_hex_cell_area(r)), c = 1 at the start, c_env = 0,
   with the paper's exposure: k_env = (6 - bonds) D_p to the outside of the intact
   sample (cd_surface_from_coordination, cd_expose_surface), and D_p more on each side
   of a bond when it breaks (bs_open_broken: cd_open_links on dem.h's broken_list).
   Which parameters: bs_spec (two sets below, bs_spec_crush and bs_spec_esys).

   API
     bs_spec bs_spec_crush(void)            examples/crush's scene (its defaults)
     bs_spec bs_spec_esys(int rows, int cols)  bench_dem's scene, the one
                                            bench/peers/esys_crush.py builds in Esys
     int bs_build(bs_sample *b, const bs_spec *sp)  0, or -1 with a message on stderr;
                                            b->dt_crit = dem_critical_dt
     int bs_open_broken(bs_sample *b)       after each dem_step: opens the links of
                                            the bonds broken in it; how many, or -1
     void bs_free(bs_sample *b)
   Needs coaldiff.h and dem.h included first, with their default (double) reals. */
#ifndef BENCH_SAMPLE_H
#define BENCH_SAMPLE_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BS_FN static inline /* no warning for what a program does not call */

typedef struct bs_spec {
    int rows, cols;
    double radius, density;               /* m = density pi r^2, I = m r^2 / 2 */
    double bond_kn, bond_ks, bond_kb;     /* dem_params' bond stiffnesses */
    double tensile, shear;                /* bond strengths (mean) */
    double spread;                        /* each bond's strength factor 1 + spread (2u - 1),
                                             u uniform from splitmix64(seed); 0: all 1 */
    unsigned long long seed;
    double contact_kn, contact_kt, restitution, friction, wall_friction;
    double local_damping, viscous_damping;
    double skin;                          /* in units of the radius */
    double plate_speed;
    double dp;                            /* D_p */
    int contacts_per_disk;                /* contact list capacity: this per disk, + 256 */
} bs_spec;

typedef struct bs_sample {
    int n, nb, cap;
    dem_real *x, *y, *vx, *vy, *th, *om, *fx, *fy, *tq, *rad, *mass, *inert;
    dem_real *rest, *ai, *aj, *strength, *cut;
    unsigned char *broken;
    int *bi, *bj, *ci, *cj, *cb, *blist;  /* bi, bj: the bonds and the links alike */
    dem_real wpx[2], wpy[2], wnx[2], wny[2], wvx[2], wvy[2], wfx[2], wfy[2];
    void *dwork, *cwork;
    dem_system s;
    cd_real *c, *g, *kenv, *cenv, *ksurf;
    unsigned char *role;
    cd_system d;
    cd_exposure e;
    double dt_crit;
    size_t bytes;                         /* every array and both work blocks */
} bs_sample;

/* examples/crush's defaults: kn = 1e4, ks = kb = 0.2 kn, strengths 60 / 70 spread 0.3
   (seed 1), contacts kn, kt = 0.25 kn, e = 0.5, mu = 0.5 (walls too), local damping
   0.7, skin 0.2, plates at 0.05, D_p = 6. */
BS_FN bs_spec bs_spec_crush(void) {
    bs_spec p;
    memset(&p, 0, sizeof p);
    p.rows = 68; p.cols = 30; p.radius = 1; p.density = 1;
    p.bond_kn = 1e4; p.bond_ks = 0.2e4; p.bond_kb = 0.2e4;
    p.tensile = 60; p.shear = 70; p.spread = 0.3; p.seed = 1;
    p.contact_kn = 1e4; p.contact_kt = 0.25e4; p.restitution = 0.5; p.friction = 0.5; p.wall_friction = 0.5;
    p.local_damping = 0.7; p.viscous_damping = 0;
    p.skin = 0.2; p.plate_speed = 0.05; p.dp = 6; p.contacts_per_disk = 8;
    return p;
}

/* bench_dem's scene (and bench/peers/esys_crush.py's): bond kn = 1e4, ks = 5e3,
   kb = 1e3, strengths 100 (a bond of rest length 2 r breaks in pure tension at 1 %
   strain), contacts kn = 1e4, kt = 5e3, e = 1, mu = 0.5, frictionless walls, viscous
   damping 0.05 / s, skin 0.2, plates at 0.01, D_p = 1. */
BS_FN bs_spec bs_spec_esys(int rows, int cols) {
    bs_spec p;
    memset(&p, 0, sizeof p);
    p.rows = rows; p.cols = cols; p.radius = 1; p.density = 1;
    p.bond_kn = 1e4; p.bond_ks = 5e3; p.bond_kb = 1e3;
    p.tensile = 100; p.shear = 100; p.spread = 0; p.seed = 0;
    p.contact_kn = 1e4; p.contact_kt = 5e3; p.restitution = 1; p.friction = 0.5; p.wall_friction = 0;
    p.local_damping = 0; p.viscous_damping = 0.05;
    p.skin = 0.2; p.plate_speed = 0.01; p.dp = 1; p.contacts_per_disk = 4;
    return p;
}

BS_FN double bs__uniform(unsigned long long *state) { /* splitmix64, in [0, 1) */
    unsigned long long z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

BS_FN void *bs__alloc(bs_sample *b, size_t count, size_t size, int *fail) {
    void *p = calloc(count ? count : 1, size);
    b->bytes += count * size;
    if (!p) *fail = 1;
    return p;
}

BS_FN void bs_free(bs_sample *b) {
    void *v[] = {b->x, b->y, b->vx, b->vy, b->th, b->om, b->fx, b->fy, b->tq, b->rad, b->mass, b->inert,
                 b->rest, b->ai, b->aj, b->strength, b->cut, b->broken, b->bi, b->bj, b->ci, b->cj, b->cb,
                 b->blist, b->dwork, b->cwork, b->c, b->g, b->kenv, b->cenv, b->ksurf, b->role};
    size_t k;
    for (k = 0; k < sizeof v / sizeof v[0]; ++k) free(v[k]);
    memset(b, 0, sizeof *b);
}

BS_FN int bs__arrays(bs_sample *b) {
    size_t n = (size_t)b->n, nb = (size_t)b->nb, cap = (size_t)b->cap, R = sizeof(dem_real), C = sizeof(cd_real);
    int fail = 0;
    b->x = bs__alloc(b, n, R, &fail); b->y = bs__alloc(b, n, R, &fail);
    b->vx = bs__alloc(b, n, R, &fail); b->vy = bs__alloc(b, n, R, &fail);
    b->th = bs__alloc(b, n, R, &fail); b->om = bs__alloc(b, n, R, &fail);
    b->fx = bs__alloc(b, n, R, &fail); b->fy = bs__alloc(b, n, R, &fail); b->tq = bs__alloc(b, n, R, &fail);
    b->rad = bs__alloc(b, n, R, &fail); b->mass = bs__alloc(b, n, R, &fail); b->inert = bs__alloc(b, n, R, &fail);
    b->rest = bs__alloc(b, nb, R, &fail); b->ai = bs__alloc(b, nb, R, &fail); b->aj = bs__alloc(b, nb, R, &fail);
    b->strength = bs__alloc(b, nb, R, &fail); b->broken = bs__alloc(b, nb, 1, &fail);
    b->bi = bs__alloc(b, nb, sizeof(int), &fail); b->bj = bs__alloc(b, nb, sizeof(int), &fail);
    b->blist = bs__alloc(b, nb, sizeof(int), &fail);
    b->ci = bs__alloc(b, cap, sizeof(int), &fail); b->cj = bs__alloc(b, cap, sizeof(int), &fail);
    b->cb = bs__alloc(b, cap, sizeof(int), &fail); b->cut = bs__alloc(b, cap, R, &fail);
    b->c = bs__alloc(b, n, C, &fail); b->g = bs__alloc(b, nb, C, &fail);
    b->kenv = bs__alloc(b, n, C, &fail); b->cenv = bs__alloc(b, n, C, &fail); b->ksurf = bs__alloc(b, n, C, &fail);
    b->role = bs__alloc(b, n, 1, &fail);
    return fail ? -1 : 0;
}

/* dem.h's system: particles, bonds, plates, contact list, parameters. */
BS_FN int bs__mechanics(bs_sample *b, const bs_spec *sp, double top) {
    dem_system *s = &b->s;
    long where = -1;
    int st, fail = 0;
    b->wpx[0] = 0; b->wpy[0] = 0; b->wnx[0] = 0; b->wny[0] = 1;
    b->wpx[1] = 0; b->wpy[1] = (dem_real)(top + sp->radius); b->wnx[1] = 0; b->wny[1] = -1;
    b->wvx[0] = b->wvx[1] = 0;
    b->wvy[0] = (dem_real)sp->plate_speed; b->wvy[1] = (dem_real)-sp->plate_speed;
    *s = dem_default_system();
    s->p.n = b->n; s->p.x = b->x; s->p.y = b->y; s->p.vx = b->vx; s->p.vy = b->vy;
    s->p.theta = b->th; s->p.omega = b->om; s->p.fx = b->fx; s->p.fy = b->fy; s->p.torque = b->tq;
    s->p.radius = b->rad; s->p.mass = b->mass; s->p.inertia = b->inert; s->p.flag = NULL;
    s->b.n = b->nb; s->b.i = b->bi; s->b.j = b->bj; s->b.rest = b->rest; s->b.ai = b->ai; s->b.aj = b->aj;
    s->b.broken = b->broken; s->b.strength = sp->spread != 0 ? b->strength : NULL;
    s->w.n = 2; s->w.px = b->wpx; s->w.py = b->wpy; s->w.nx = b->wnx; s->w.ny = b->wny;
    s->w.vx = b->wvx; s->w.vy = b->wvy; s->w.fx = b->wfx; s->w.fy = b->wfy; s->w.mode = NULL;
    s->c.cap = b->cap; s->c.n = 0; s->c.i = b->ci; s->c.j = b->cj; s->c.bond = b->cb; s->c.ut = b->cut;
    s->broken_list = b->blist; s->broken_cap = b->nb; /* room for every bond: never short */
    s->prm.bond_kn = sp->bond_kn; s->prm.bond_ks = sp->bond_ks; s->prm.bond_kb = sp->bond_kb;
    s->prm.bond_lambda = 1;
    s->prm.bond_tensile_strength = sp->tensile; s->prm.bond_shear_strength = sp->shear;
    s->prm.contact_kn = sp->contact_kn; s->prm.contact_kt = sp->contact_kt;
    s->prm.restitution = sp->restitution; s->prm.friction = sp->friction; s->prm.wall_friction = sp->wall_friction;
    s->prm.local_damping = sp->local_damping; s->prm.viscous_damping = sp->viscous_damping;
    s->prm.skin = sp->skin * sp->radius;
    s->work_bytes = dem_work_bytes(s);
    s->work = b->dwork = bs__alloc(b, s->work_bytes, 1, &fail);
    if (fail) {
        fprintf(stderr, "bench_sample: out of memory for dem.h's work block\n");
        return -1;
    }
    if ((st = dem_bonds_init(s)) != DEM_OK || (st = dem_check(s, &where)) != DEM_OK ||
        (st = dem_prepare(s)) != DEM_OK || (st = dem_critical_dt(s, &b->dt_crit)) != DEM_OK) {
        fprintf(stderr, "bench_sample: dem set-up (item %ld): %s\n", where, dem_status_message(st));
        return -1;
    }
    return 0;
}

/* coaldiff.h's system on the bonds, with the paper's exposure. */
BS_FN int bs__diffusion(bs_sample *b, const bs_spec *sp) {
    cd_system *d = &b->d;
    long where = -1;
    int i, k, st, fail = 0;
    for (i = 0; i < b->n; ++i) b->c[i] = 1;
    for (k = 0; k < b->nb; ++k) b->g[k] = (cd_real)sp->dp;
    *d = cd_default_system();
    d->p.n = b->n; d->p.c = b->c; d->p.measure = NULL; d->p.measure_all = dem_hex_cell_area((dem_real)sp->radius);
    d->p.role = b->role; d->p.k_env = b->kenv; d->p.c_env = b->cenv;
    d->l.n = b->nb; d->l.i = b->bi; d->l.j = b->bj; d->l.g = b->g;
    d->work_bytes = cd_work_bytes(d, CD_EULER);
    d->work = b->cwork = bs__alloc(b, d->work_bytes, 1, &fail);
    if (fail) {
        fprintf(stderr, "bench_sample: out of memory for coaldiff.h's work block\n");
        return -1;
    }
    b->e = cd_default_exposure();
    b->e.k_surface = b->ksurf; b->e.open_all = (cd_real)sp->dp;
    b->e.k_env = b->kenv; b->e.role = b->role; b->e.g = b->g;
    st = cd_surface_from_coordination(d, 6, sp->dp, b->ksurf);
    if (st == CD_OK) st = cd_expose_surface(d, &b->e);
    if (st == CD_OK) st = cd_check(d, &where);
    if (st == CD_OK) st = cd_prepare(d);
    if (st != CD_OK) {
        fprintf(stderr, "bench_sample: diffusion set-up (item %ld): %s\n", where, cd_status_message(st));
        return -1;
    }
    return 0;
}

BS_FN int bs_build(bs_sample *b, const bs_spec *sp) {
    dem_hex h = dem_default_hex();
    unsigned long long rng = sp->seed * 0x2545F4914F6CDD1DULL + 12345;
    double top = 0, r = sp->radius;
    int i, k, st;
    memset(b, 0, sizeof *b);
    h.rows = sp->rows; h.cols = sp->cols; h.radius = (dem_real)r; h.periodic_x = 0;
    if ((st = dem_hex_counts(&h, &b->n, &b->nb)) != DEM_OK) {
        fprintf(stderr, "bench_sample: dem_hex_counts: %s\n", dem_status_message(st));
        return -1;
    }
    b->cap = sp->contacts_per_disk * b->n + 256;
    if (bs__arrays(b)) {
        fprintf(stderr, "bench_sample: out of memory for %d x %d\n", sp->rows, sp->cols);
        return -1;
    }
    if ((st = dem_hex_build(&h, b->x, b->y, NULL, b->n, b->bi, b->bj, b->nb)) != DEM_OK) {
        fprintf(stderr, "bench_sample: dem_hex_build: %s\n", dem_status_message(st));
        return -1;
    }
    for (i = 0; i < b->n; ++i) {
        b->rad[i] = (dem_real)r;
        b->mass[i] = (dem_real)(sp->density * 3.14159265358979323846 * r * r);
        b->inert[i] = dem_disk_inertia(b->mass[i], b->rad[i]);
        if (b->y[i] > top) top = b->y[i];
    }
    for (k = 0; k < b->nb; ++k) b->strength[k] = (dem_real)(1 + sp->spread * (2 * bs__uniform(&rng) - 1));
    if (bs__mechanics(b, sp, top)) return -1;
    return bs__diffusion(b, sp);
}

BS_FN int bs_open_broken(bs_sample *b) {
    int st, opened = 0, n = b->s.n_broken < b->s.broken_cap ? b->s.n_broken : b->s.broken_cap;
    if (n == 0) return 0;
    if ((st = cd_open_links(&b->d, &b->e, b->blist, n, &opened)) != CD_OK) {
        fprintf(stderr, "bench_sample: opening broken bonds: %s\n", cd_status_message(st));
        return -1;
    }
    return opened;
}

#undef BS_FN

#endif /* BENCH_SAMPLE_H */
