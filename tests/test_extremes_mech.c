/* test_extremes_mech.c - dem.h and lbm.h at the extremes: each case either
   gives a result within a stated error or returns its status; never a silent
   NaN or infinity. Prints one line per case ("extreme: CASE -> OUTCOME"), the
   table README.md quotes. The references are closed forms (velocity Verlet's
   bounded energy error on a harmonic system, free fall, Taylor-Green decay,
   Poiseuille, uniform acceleration), never the code's own earlier output.
   Build: cc -std=c99 -O2 -Wall -Wextra -Wpedantic -I. tests/test_extremes_mech.c -lgsl -lgslcblas -lm */
#include <float.h>
#include <stddef.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dem.h"
#include "lbm.h"
#include "dem_test_util.h"

#define PI 3.14159265358979323846

static int is_finite(double v) { return v == v && v - v == 0; }

static int all_finite(const dem_real *a, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!(a[i] == a[i]) || a[i] - a[i] != 0) return 0;
    return 1;
}

/* ==== DEM ==================================================================== */

/* A deterministic number in [-1, 1). */
static double wiggle(unsigned *state) {
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / 8388608.0 - 1.0;
}

/* A bonded 4 x 4 hexagonal sample (14 disks, r = 1, m = 1), bonds kn = ks = 1e4,
   kb = 100, contacts kn = kt = 1e4, every disk kicked at random to speed v0. */
static int hex_sample(world *w, double v0) {
    dem_hex h = dem_default_hex();
    int np, nl, i, st;
    unsigned seed = 12345u;
    h.rows = 4; h.cols = 4; h.radius = 1; h.periodic_x = 0;
    if ((st = dem_hex_counts(&h, &np, &nl)) != DEM_OK) return st;
    world_alloc(w, np, nl, 0, 8 * np);
    if ((st = dem_hex_build(&h, w->s.p.x, w->s.p.y, NULL, np, w->bi, w->bj, nl)) != DEM_OK) return st;
    for (i = 0; i < np; ++i) {
        set_disk(w, i, w->s.p.x[i], w->s.p.y[i], 1, 1);
        w->s.p.vx[i] = (dem_real)(v0 * wiggle(&seed));
        w->s.p.vy[i] = (dem_real)(v0 * wiggle(&seed));
        w->s.p.omega[i] = (dem_real)(v0 * wiggle(&seed));
    }
    w->s.prm.bond_kn = 1e4; w->s.prm.bond_ks = 1e4; w->s.prm.bond_kb = 100;
    w->s.prm.contact_kn = 1e4; w->s.prm.contact_kt = 1e4;
    return dem_bonds_init(&w->s);
}

static double total_energy(const dem_system *s) {
    dem_stats e;
    return dem_get_stats(s, &e) == DEM_OK ? e.total : NAN;
}

/* The bound on velocity Verlet's energy error for a linear system whose fastest
   mode has frequency w: the shadow energy H~ = E - (w h)^2/8 w^2 x^2 is exact, so
   E / H~ lies in [1, 1 / (1 - (w h / 2)^2)] mode by mode. With Gershgorin's
   bound w^2 <= 24 k / m (six bonds, shear coupling of the rotations) = 12 /
   dt_crit^2, for w h < 2. Returns inf where the bound does not apply. */
static double verlet_bound(double dt_over_crit) {
    double q = 12 * dt_over_crit * dt_over_crit / 4;
    return q < 1 ? q / (1 - q) : HUGE_VAL;
}

/* The status's name (the message up to its colon). */
static const char *status_name(const char *m) {
    static char buf[4][64];
    static int next;
    const char *c = strchr(m, ':');
    size_t n = c ? (size_t)(c - m) : strlen(m);
    char *b = buf[next++ & 3];
    if (n >= sizeof buf[0]) n = sizeof buf[0] - 1;
    memcpy(b, m, n);
    b[n] = 0;
    return b;
}
static const char *dem_name(int st) { return st ? status_name(dem_status_message(st)) : "ok"; }

static void dem_case_line(const char *name, int st, const char *extra) {
    printf("extreme: %-44s -> %s%s\n", name, dem_name(st), extra);
}

static const double DT_MULT[8] = {1e-6, 0.1, 0.5, 0.9, 1.0, 1.5, 3, 10};

/* The time-step sweep on the bonded sample: 2000 steps (200 at 1e-6 dt_crit). */
static void test_dem_time_steps_sample(void) {
    int m;
    for (m = 0; m < 8; ++m) {
        world w;
        dem_system *s = &w.s;
        double dtc, e0, emax = 0, bound = verlet_bound(DT_MULT[m]);
        int k, st, nsteps = m == 0 ? 200 : 2000, silent = 0;
        char name[80], extra[160];
        hex_sample(&w, 1e-3);
        s->prm.allow_large_dt = 1; /* past dt_crit too: what the blow-up checks say */
        dtc = crit_dt(s);
        st = dem_prepare(s);
        e0 = total_energy(s);
        for (k = 0; k < nsteps && st == DEM_OK; ++k) {
            double e;
            st = dem_step(s, DT_MULT[m] * dtc);
            if (st != DEM_OK) break;
            if (!all_finite(s->p.x, w.np) || !all_finite(s->p.y, w.np) || !all_finite(s->p.vx, w.np)) silent = 1;
            e = fabs(total_energy(s) - e0) / e0;
            if (!(e <= emax)) emax = e;
        }
        snprintf(name, sizeof name, "bonded hex sample, dt = %g dt_crit", DT_MULT[m]);
        CHECK(!silent, "%s: NaN positions under an OK status", name);
        if (st == DEM_OK) {
            CHECK(emax <= bound, "%s: energy off by %.3g > bound %.3g", name, emax, bound);
            snprintf(extra, sizeof extra, ", %d steps, energy within %.1e (bound %.1e)", nsteps, emax, bound);
        } else {
            CHECK(st == DEM_ERR_BLOW_UP || st == DEM_ERR_NON_FINITE, "%s: %s", name, dem_status_message(st));
            CHECK(DT_MULT[m] > 0.577, "%s: a status below the stability limit: %s", name, dem_status_message(st));
            snprintf(extra, sizeof extra, " after %d steps", k + 1);
        }
        dem_case_line(name, st, extra);
        world_free(&w);
    }
}

/* Two unit disks (r = 1, m = 1) approaching head-on at relative speed 2 v, with
   contact stiffness k (and stiffness / mass / radius scaled by the caller);
   the Verlet skin is 0.1 r. Runs until they separate (or max steps); returns the
   status, and the kinetic energy after / before in *ratio. */
static int pair_collide(double k, double m, double r, double v, double dt_mult, double e, double *ratio,
                        int *steps, int *silent) {
    world w;
    dem_system *s = &w.s;
    double dtc, ke0;
    int st, n;
    world_alloc(&w, 2, 0, 0, 8);
    set_disk(&w, 0, 0, 0, r, m);
    set_disk(&w, 1, 2.05 * r, 0, r, m);
    s->p.vx[0] = (dem_real)v; s->p.vx[1] = (dem_real)-v;
    s->prm.contact_kn = k; s->prm.contact_kt = k; s->prm.restitution = e; s->prm.skin = 0.1 * r;
    s->prm.allow_large_dt = 1; /* past dt_crit too: what the blow-up checks say */
    dtc = crit_dt(s);
    ke0 = m * v * v;
    st = dem_prepare(s);
    *silent = 0;
    for (n = 0; n < 100000 && st == DEM_OK; ++n) {
        st = dem_step(s, dt_mult * dtc);
        if (st == DEM_OK && (!all_finite(s->p.x, 2) || !all_finite(s->p.vx, 2))) *silent = 1;
        if (s->p.x[1] - s->p.x[0] > 2.05 * r && s->p.vx[1] > 0) break;
    }
    *ratio = 0.5 * m * ((double)s->p.vx[0] * s->p.vx[0] + (double)s->p.vx[1] * s->p.vx[1]) / ke0;
    *steps = n + 1;
    world_free(&w);
    return st;
}

/* The colliding pair across the time steps: kinetic energy after the bounce
   (e = 1, no dashpot) within the Verlet bound of a single spring (w^2 = 2 k / m,
   q = (w h / 2)^2 = dt^2 / (2 dt_crit^2)), or a status. */
static void test_dem_time_steps_pair(void) {
    int m;
    for (m = 0; m < 8; ++m) {
        double ratio, q = 0.5 * DT_MULT[m] * DT_MULT[m], bound = q < 1 ? q / (1 - q) : HUGE_VAL;
        int st, steps, silent;
        char name[80], extra[160];
        /* approach speed: 1e-3 r per dt_crit, the overlap peaks at 1e-3 r */
        /* beyond the spring's own limit (dt > sqrt(2) dt_crit) a bounce lasts a step or
           two, too short to grow: the stated bound is then a factor 2 */
        if (!(bound < 1)) bound = 1;
        st = pair_collide(1e4, 1, 1, 1e-3 / 1e-2, DT_MULT[m], 1, &ratio, &steps, &silent);
        snprintf(name, sizeof name, "colliding pair, dt = %g dt_crit", DT_MULT[m]);
        CHECK(!silent, "%s: NaN under an OK status", name);
        if (st == DEM_OK) {
            CHECK(fabs(ratio - 1) <= bound, "%s: energy after / before = %.6g, bound %.3g", name, ratio, bound);
            snprintf(extra, sizeof extra, ", kinetic energy after / before - 1 = %.1e (bound %.1e)", ratio - 1, bound);
        } else {
            CHECK(st == DEM_ERR_BLOW_UP || st == DEM_ERR_NON_FINITE, "%s: %s", name, dem_status_message(st));
            snprintf(extra, sizeof extra, " after %d steps", steps);
        }
        dem_case_line(name, st, extra);
    }
}

/* A snapshot of everything dem.h may write, to compare before and after. */
typedef struct snap {
    unsigned char *bytes;
    size_t n;
} snap;

static size_t snap_arrays(const world *w, unsigned char *out) {
    const dem_system *s = &w->s;
    size_t n = 0, R = sizeof(dem_real) * (size_t)w->np, B = sizeof(dem_real) * (size_t)w->nb;
    size_t C = sizeof(int) * (size_t)w->cap, W = sizeof(dem_real) * (size_t)w->nw;
#define SNAP(ptr, len) do { if (out) memcpy(out + n, (ptr), (len)); n += (len); } while (0)
    SNAP(s->p.x, R); SNAP(s->p.y, R); SNAP(s->p.vx, R); SNAP(s->p.vy, R); SNAP(s->p.theta, R);
    SNAP(s->p.omega, R); SNAP(s->p.fx, R); SNAP(s->p.fy, R); SNAP(s->p.torque, R);
    SNAP(s->b.rest, B); SNAP(s->b.ai, B); SNAP(s->b.aj, B); SNAP(s->b.broken, (size_t)w->nb);
    SNAP(s->w.px, W); SNAP(s->w.py, W); SNAP(s->w.vx, W); SNAP(s->w.vy, W); SNAP(s->w.fx, W); SNAP(s->w.fy, W);
    SNAP(s->c.i, C); SNAP(s->c.j, C); SNAP(s->c.bond, C); SNAP(s->c.ut, sizeof(dem_real) * (size_t)w->cap);
    SNAP(&s->c.n, sizeof s->c.n); SNAP(&s->t, sizeof s->t); SNAP(&s->rebuilds, sizeof s->rebuilds);
    SNAP(&s->n_broken_total, sizeof s->n_broken_total); SNAP(&s->n_touching, sizeof s->n_touching);
#undef SNAP
    return n;
}
static snap snap_take(const world *w) {
    snap z;
    z.n = snap_arrays(w, NULL);
    z.bytes = malloc(z.n);
    snap_arrays(w, z.bytes);
    return z;
}
static int snap_same(const world *w, const snap *z) {
    snap now = snap_take(w);
    int same = now.n == z->n && memcmp(now.bytes, z->bytes, z->n) == 0;
    free(now.bytes);
    return same;
}

/* Two unit disks (r = 1, m = 1, kn = kt = 1e4) at rest, centres d apart, unbonded. */
static void overlap_case(const char *name, double d) {
    world w;
    dem_system *s = &w.s;
    int st, k, st2 = DEM_OK, forces_ok, ever_nan = 0, n_blow = 0;
    double dt, ratio, bound = verlet_bound(0.1), fsum;
    char extra[200];
    world_alloc(&w, 2, 0, 0, 8);
    set_disk(&w, 0, 0, 0, 1, 1);
    set_disk(&w, 1, d, 0, 1, 1);
    s->prm.contact_kn = 1e4; s->prm.contact_kt = 1e4; s->prm.skin = 0.5;
    dt = 0.1 * crit_dt(s);
    st = dem_prepare(s);
    forces_ok = all_finite(s->p.fx, 2) && all_finite(s->p.fy, 2);
    fsum = fabs((double)s->p.fx[0] + s->p.fx[1]) + fabs((double)s->p.fy[0] + s->p.fy[1]);
    CHECK(forces_ok && fsum == 0, "%s: forces finite and opposite (%g %g)", name, (double)s->p.fx[0], (double)s->p.fx[1]);
    CHECK(s->p.fx[1] > 0 && s->p.fy[1] == 0, "%s: pushed apart along +x (%g, %g)", name, (double)s->p.fx[1], (double)s->p.fy[1]);
    if (2 - d > 1) CHECK(st == DEM_ERR_BLOW_UP, "%s: prepare gives %s", name, dem_status_message(st));
    else CHECK(st == DEM_OK, "%s: prepare gives %s", name, dem_status_message(st));
    /* step on regardless: the pair must separate, finite, along x */
    for (k = 0; k < 20000; ++k) {
        int s1 = dem_step(s, dt);
        if (s1 == DEM_ERR_BLOW_UP) ++n_blow;
        if (s1 != DEM_OK && s1 != DEM_ERR_BLOW_UP) { st2 = s1; break; }
        if (!all_finite(s->p.x, 2) || !all_finite(s->p.vx, 2)) ever_nan = 1;
        if (s->p.x[1] - s->p.x[0] > 2.2) break;
    }
    ratio = 0.5 * ((double)s->p.vx[0] * s->p.vx[0] + (double)s->p.vx[1] * s->p.vx[1]) / (0.5 * 1e4 * (2 - d) * (2 - d));
    CHECK(st2 == DEM_OK && !ever_nan && s->p.x[1] - s->p.x[0] > 2.2 && s->p.y[0] == 0 && s->p.y[1] == 0,
          "%s: stepping on separates the pair (%s)", name, dem_status_message(st2));
    CHECK(fabs(ratio - 1) <= bound, "%s: kinetic energy out / spring energy in = %.6g (bound %.3g)", name, ratio, bound);
    /* dem_step keeps saying DEM_ERR_BLOW_UP while the overlap exceeds a radius */
    CHECK(2 - d > 1.01 ? n_blow > 0 : 2 - d <= 1 ? n_blow == 0 : 1, "%s: %d steps reported DEM_ERR_BLOW_UP", name, n_blow);
    snprintf(extra, sizeof extra,
             " from dem_prepare, forces finite along x; stepping on: DEM_ERR_BLOW_UP for %d steps, then ok, apart, "
             "energy out / in - 1 = %.1e (bound %.1e)", n_blow, ratio - 1, bound);
    dem_case_line(name, st, extra);
    world_free(&w);
}

static void test_dem_overlap(void) {
    world w;
    snap z;
    int st;
    overlap_case("pair, coincident centres (overlap 2 r)", 0);
    overlap_case("pair, overlap 1.5 r", 0.5);
    overlap_case("pair, overlap 1.000001 r", 1 - 1e-6);
    overlap_case("pair, overlap exactly r", 1);
    overlap_case("pair, overlap 0.5 r", 1.5);
    /* a bond between coincident disks has no direction */
    world_alloc(&w, 2, 1, 0, 8);
    set_disk(&w, 0, 3, 3, 1, 1); set_disk(&w, 1, 3, 3, 1, 1);
    w.bi[0] = 0; w.bj[0] = 1;
    z = snap_take(&w);
    st = dem_bonds_init(&w.s);
    CHECK(st == DEM_ERR_BAD_BOND && snap_same(&w, &z), "bond of coincident disks: %s", dem_status_message(st));
    dem_case_line("bond between coincident centres", st, " from dem_bonds_init, nothing written");
    free(z.bytes);
    world_free(&w);
}

static void test_dem_tiny_systems(void) {
    world w;
    dem_system *s = &w.s;
    dem_stats e;
    int st, k, exact = 1;
    double dt;
    /* no disks at all */
    world_alloc(&w, 0, 0, 0, 0);
    st = dem_prepare(s);
    CHECK(st == DEM_OK && dem_step(s, 1e-3) == DEM_OK && crit_dt(s) == HUGE_VAL, "zero disks: %s",
          dem_status_message(st));
    CHECK(dem_get_stats(s, &e) == DEM_OK && e.total == 0, "zero disks: energy 0");
    dem_case_line("zero disks", st, ", dem_step ok, dem_critical_dt = inf (no limit), energy 0");
    world_free(&w);
    /* one disk in free fall: velocity Verlet is exact under a constant force */
    world_alloc(&w, 1, 0, 0, 4);
    set_disk(&w, 0, 0, 0, 1, 2);
    s->p.vx[0] = 3; s->p.vy[0] = 1;
    s->prm.gravity_y = -9.81; s->prm.skin = 1e3;
    dt = 1.0 / 64;
    st = dem_prepare(s);
    for (k = 1; k <= 64 && st == DEM_OK; ++k) {
        double t = k * dt;
        st = dem_step(s, dt);
        exact &= fabs(s->p.x[0] - 3 * t) <= 1e-13 && fabs(s->p.y[0] - (t - 0.5 * 9.81 * t * t)) <= 1e-13 &&
                 fabs(s->p.vy[0] - (1 - 9.81 * t)) <= 1e-13;
    }
    CHECK(st == DEM_OK && exact, "one disk in free fall: %s", dem_status_message(st));
    dem_case_line("one disk, free fall, 64 steps", st, ", on the parabola to 1e-13 (Verlet is exact for constant force)");
    world_free(&w);
    /* one disk, every stiffness zero: no critical step */
    world_alloc(&w, 1, 0, 0, 4);
    set_disk(&w, 0, 0, 0, 1, 1);
    s->prm.contact_kn = s->prm.contact_kt = s->prm.bond_kn = s->prm.bond_ks = 0;
    dt = crit_dt(s);
    st = dem_prepare(s);
    CHECK(dt == HUGE_VAL && st == DEM_OK && dem_step(s, 0.1 * dt) == DEM_ERR_BAD_STEP && dem_step(s, 1e3) == DEM_OK,
          "no stiffness: dt_crit %g", dt);
    dem_case_line("one disk, all stiffnesses 0", dem_step(s, 0.1 * dt),
                  " for 0.1 dem_critical_dt (which is inf: no spring, no limit; a finite dt steps)");
    world_free(&w);
    /* a hexagonal packing without bonds, disks exactly touching: stays put */
    {
        dem_hex h = dem_default_hex();
        int np, nl, i, still = 1;
        h.rows = 4; h.cols = 4; h.radius = 1; h.periodic_x = 0;
        dem_hex_counts(&h, &np, &nl);
        world_alloc(&w, np, 0, 0, 8 * np);
        {
            int *li = malloc(sizeof(int) * (size_t)nl), *lj = malloc(sizeof(int) * (size_t)nl);
            dem_hex_build(&h, s->p.x, s->p.y, NULL, np, li, lj, nl);
            free(li); free(lj);
        }
        for (i = 0; i < np; ++i) set_disk(&w, i, s->p.x[i], s->p.y[i], 1, 1);
        s->prm.contact_kn = s->prm.contact_kt = 1e4;
        st = dem_prepare(s);
        for (k = 0; k < 1000 && st == DEM_OK; ++k) st = dem_step(s, 0.1 * crit_dt(s));
        for (i = 0; i < np; ++i) still &= fabs(s->p.vx[i]) + fabs(s->p.vy[i]) + fabs(s->p.omega[i]) <= 1e-12;
        CHECK(st == DEM_OK && still, "no bonds: %s", dem_status_message(st));
        dem_case_line("14 touching disks, no bonds, 1000 steps", st, ", at rest to 1e-12 (contacts at zero overlap)");
        world_free(&w);
    }
}

/* The colliding pair with stiffness, mass and radius from tiny to huge, the
   approach speed scaled (1e-3 r per dt_crit) and the skin 0.1 r: the same
   dimensionless problem, so the same energy error (within Verlet's bound at
   0.1 dt_crit); and at a fixed 1 m/s on the softest spring the overlap passes
   a radius, a status. */
static void scale_case(const char *what, double k, double m, double r) {
    double ratio, bound = 0.5 * 0.01 / (1 - 0.5 * 0.01);
    int st, steps, silent;
    char name[80], extra[160];
    st = pair_collide(k, m, r, 1e-3 * r / sqrt(m / k), 0.1, 1, &ratio, &steps, &silent);
    snprintf(name, sizeof name, "colliding pair, %s", what);
    CHECK(st == DEM_OK && !silent && fabs(ratio - 1) <= bound, "%s: %s, energy ratio %.6g", name,
          dem_status_message(st), ratio);
    snprintf(extra, sizeof extra, ", energy after / before - 1 = %.1e (bound %.1e)", ratio - 1, bound);
    dem_case_line(name, st, extra);
}

static void test_dem_scales(void) {
    static const double K[5] = {1e-9, 1e-3, 1, 1e6, 1e12};
    int i, st, steps, silent;
    double ratio;
    char what[64];
    for (i = 0; i < 5; ++i) {
        snprintf(what, sizeof what, "stiffness %g N/m", K[i]);
        scale_case(what, K[i], 1, 1);
    }
    for (i = 0; i < 5; ++i) {
        snprintf(what, sizeof what, "mass %g kg", K[i]);
        scale_case(what, 1e4, K[i], 1);
    }
    for (i = 0; i < 5; ++i) {
        static const double R[5] = {1e-6, 1e-3, 1, 1e3, 1e6};
        double r = R[i];
        snprintf(what, sizeof what, "radius %g m", r);
        scale_case(what, 1e4, 1, r);
    }
    st = pair_collide(1e-9, 1, 1, 1, 0.1, 1, &ratio, &steps, &silent);
    CHECK((st == DEM_ERR_BLOW_UP || st == DEM_ERR_NON_FINITE) && !silent, "soft spring at 1 m/s: %s",
          dem_status_message(st));
    {
        char extra[96];
        snprintf(extra, sizeof extra, " after %d steps (the disks run through each other)", steps);
        dem_case_line("colliding pair, stiffness 1e-9 N/m at 1 m/s", st, extra);
    }
}

/* A disk (r = 1, m = 1) resting on a floor under gravity, sent sliding at 1 m/s. */
static int slide_case(double mu, double *vx, double *omega, double *drift) {
    world w;
    dem_system *s = &w.s;
    int st, k;
    double dt, e0 = 0, kn = 1e4, g = 10, emax = 0;
    world_alloc(&w, 1, 0, 1, 4);
    set_disk(&w, 0, 0, 1 - g / kn, 1, 1);
    w.wnx[0] = 0; w.wny[0] = 1;
    s->p.vx[0] = 1;
    s->prm.contact_kn = s->prm.contact_kt = kn; s->prm.friction = s->prm.wall_friction = mu;
    s->prm.gravity_y = -g; s->prm.skin = 0.5;
    dt = 0.1 * crit_dt(s);
    st = dem_prepare(s);
    for (k = 0; k <= 2000 && st == DEM_OK; ++k) {
        double e, ov = 1 - (double)s->p.y[0];
        e = 0.5 * ((double)s->p.vx[0] * s->p.vx[0] + (double)s->p.vy[0] * s->p.vy[0]) +
            0.25 * (double)s->p.omega[0] * s->p.omega[0] + g * s->p.y[0] +
            (ov > 0 ? 0.5 * kn * ov * ov + 0.5 * kn * (double)s->c.ut[0] * s->c.ut[0] : 0);
        if (k == 0) e0 = e;
        if (fabs(e - e0) > emax) emax = fabs(e - e0);
        if (k < 2000) st = dem_step(s, dt);
    }
    *vx = s->p.vx[0]; *omega = s->p.omega[0]; *drift = emax / e0;
    world_free(&w);
    return st;
}

static void test_dem_friction(void) {
    double vx, om, drift;
    int st;
    char extra[160];
    st = slide_case(0, &vx, &om, &drift);
    CHECK(st == DEM_OK && vx == 1 && om == 0, "mu = 0: vx %.17g omega %g", vx, om);
    dem_case_line("disk sliding on a floor, friction 0", st, ", slides on: vx = 1 and omega = 0 exactly");
    st = slide_case(1e12, &vx, &om, &drift);
    /* no slip ever: the tangential spring is conservative, energy within Verlet's bound
       at 0.1 dt_crit of the stiffer (rotational, w^2 = kt r^2 / I + kt / m = 3 kt / m) mode */
    CHECK(st == DEM_OK && drift <= verlet_bound(0.1), "mu = 1e12: %s, drift %.3g", dem_status_message(st), drift);
    snprintf(extra, sizeof extra, ", sticks (tangential spring never cut), energy within %.1e (bound %.1e)", drift,
             verlet_bound(0.1));
    dem_case_line("disk sliding on a floor, friction 1e12", st, extra);
    st = slide_case(1e300, &vx, &om, &drift);
    CHECK(st == DEM_OK && drift <= verlet_bound(0.1), "mu = 1e300: %s, drift %.3g", dem_status_message(st), drift);
    snprintf(extra, sizeof extra, ", as 1e12: energy within %.1e", drift);
    dem_case_line("disk sliding on a floor, friction 1e300", st, extra);
}

/* Rebound of the pair: speed out / speed in against the nominal e. The dashpot's
   force is cut at zero (no attraction), so the disks leave before the overlap
   closes and the rebound is above e. As e -> 0, zeta -> 1 (critical damping):
   the overlap is x = v t exp(-w t), the force m (w^2 x + 2 w x') = m w v
   exp(-w t) (2 - w t) vanishes at w t = 2, where x' = -v exp(-2), and the
   disks leave at that speed: a rebound of exp(-2) = 0.1353, never 0. */
static void test_dem_restitution(void) {
    static const double E[4] = {1, 0.5, 1e-300, 4.9406564584124654e-324};
    int i;
    for (i = 0; i < 4; ++i) {
        double ratio, eff;
        int st, steps, silent;
        char name[80], extra[160];
        st = pair_collide(1e4, 1, 1, 0.1, 0.01, E[i], &ratio, &steps, &silent);
        eff = sqrt(ratio);
        snprintf(name, sizeof name, "colliding pair, restitution %g", E[i]);
        CHECK(st == DEM_OK && !silent && eff == eff, "%s: %s", name, dem_status_message(st));
        if (i == 0) CHECK(fabs(eff - 1) <= 1e-4, "%s: %.6g", name, eff);
        else if (i == 1) CHECK(eff >= 0.5 && eff <= 0.6, "%s: %.6g", name, eff);
        else CHECK(fabs(eff - exp(-2.0)) <= 5e-3, "%s: %.6g against exp(-2)", name, eff);
        snprintf(extra, sizeof extra, ", rebound speed ratio %.4f%s", eff,
                 i == 1 ? " (above e: the dashpot force is cut at zero)"
                 : i >= 2 ? " (the critically damped limit exp(-2) = 0.1353, never 0)" : "");
        dem_case_line(name, st, extra);
    }
}

typedef struct bad_param {
    const char *name;
    size_t offset;
    double value;
} bad_param;
#define BP(field, v) { #field " = " #v, offsetof(dem_params, field), v }

static void test_dem_bad_params(void) {
    const bad_param bad[] = {
        BP(contact_kn, -1), BP(contact_kn, NAN), BP(contact_kn, HUGE_VAL), BP(contact_kt, -1e-300),
        BP(friction, -1), BP(friction, HUGE_VAL), BP(wall_friction, NAN), BP(bond_kn, -1), BP(bond_ks, HUGE_VAL),
        BP(bond_kb, -1), BP(bond_lambda, 0), BP(restitution, 0), BP(restitution, 1.0000000000000002),
        BP(restitution, NAN), BP(local_damping, 1), BP(local_damping, -1e-9), BP(viscous_damping, -1),
        BP(bond_tensile_strength, 0), BP(bond_shear_strength, NAN), BP(gravity_y, HUGE_VAL), BP(skin, 0),
        BP(skin, HUGE_VAL)};
    int n = (int)(sizeof bad / sizeof bad[0]), k, refused_prep = 0, refused_step = 0, bad_step_first = -1;
    for (k = 0; k < n; ++k) {
        world w;
        snap z;
        int st1, st2;
        long where;
        double dt;
        /* the bonded sample plus an overlapping unbonded pair, so every force law is in play */
        hex_sample(&w, 1e-3);
        dt = 0.1 * crit_dt(&w.s);
        /* invalid before dem_prepare: refused, nothing changed */
        *(double *)((char *)&w.s.prm + bad[k].offset) = bad[k].value;
        z = snap_take(&w);
        st1 = dem_prepare(&w.s);
        CHECK(st1 == DEM_ERR_BAD_PARAMS && dem_check(&w.s, &where) == DEM_ERR_BAD_PARAMS && snap_same(&w, &z),
              "%s: dem_prepare %s", bad[k].name, dem_status_message(st1));
        refused_prep += st1 == DEM_ERR_BAD_PARAMS && snap_same(&w, &z);
        free(z.bytes);
        world_free(&w);
        /* invalid after dem_prepare: dem_step must refuse it too, nothing changed */
        hex_sample(&w, 1e-3);
        w.s.b.broken[0] = 1; /* bond 0 broken and its pair pressed together: the contact law runs */
        w.s.p.x[w.bj[0]] -= (dem_real)(0.01 * (w.s.p.x[w.bj[0]] - w.s.p.x[w.bi[0]]));
        w.s.p.y[w.bj[0]] -= (dem_real)(0.01 * (w.s.p.y[w.bj[0]] - w.s.p.y[w.bi[0]]));
        dem_prepare(&w.s);
        *(double *)((char *)&w.s.prm + bad[k].offset) = bad[k].value;
        z = snap_take(&w);
        st2 = dem_step(&w.s, dt);
        if (st2 == DEM_ERR_BAD_PARAMS && snap_same(&w, &z)) ++refused_step;
        else if (bad_step_first < 0) bad_step_first = k;
        printf("extreme:   %-42s    dem_prepare -> %s; set after dem_prepare, dem_step -> %s%s\n", bad[k].name,
               dem_name(st1), dem_name(st2), snap_same(&w, &z) ? ", state untouched" : ", state changed");
        free(z.bytes);
        world_free(&w);
    }
    /* dem.h's rule: a failed call leaves the caller's arrays as they were; a parameter
       changed between steps is as invalid as one given to dem_prepare */
    CHECK(refused_step == n, "dem_step refuses only %d of %d invalid parameters set after dem_prepare (first: %s)",
          refused_step, n, bad_step_first >= 0 ? bad[bad_step_first].name : "-");
    printf("extreme: %-44s -> DEM_ERR_BAD_PARAMS from dem_prepare and dem_check for %d of %d, state untouched; "
           "dem_step refuses %d of %d\n", "22 invalid parameters", refused_prep, n, refused_step, n);
}

/* ==== LBM ==================================================================== */

static const char *lbm_name(int st) { return st ? status_name(lbm_status_message(st)) : "ok"; }

/* A grid and the arrays it views, owned here. */
typedef struct fluid {
    lbm_grid g;
    lbm_real *rho, *ux, *uy;
    unsigned char *type;
    size_t n;
} fluid;

static int fluid_alloc(fluid *fl, int nx, int ny, int with_types) {
    size_t n = lbm_cells(nx, ny);
    memset(fl, 0, sizeof *fl);
    fl->g = lbm_default_grid();
    fl->n = n;
    fl->g.work_bytes = lbm_work_bytes(nx, ny);
    fl->g.work = calloc(fl->g.work_bytes + 1, 1);
    fl->rho = calloc(n + 1, sizeof(lbm_real));
    fl->ux = calloc(n + 1, sizeof(lbm_real));
    fl->uy = calloc(n + 1, sizeof(lbm_real));
    fl->type = with_types ? calloc(n + 1, 1) : NULL;
    return lbm_attach(&fl->g, nx, ny, fl->type);
}

static void fluid_free(fluid *fl) {
    free(fl->g.work); free(fl->rho); free(fl->ux); free(fl->uy); free(fl->type);
}

/* the fluid's mass, as the header reads it back (compensated sum) */
static double fluid_mass(const lbm_grid *g) {
    lbm_stats s;
    lbm_get_stats(g, &s);
    return s.mass;
}

/* Taylor-Green vortex of amplitude u0 on an N x N periodic box, advected at
   (U, 0): u = U - u0 cos(kx') sin(ky), v = u0 sin(kx') cos(ky), x' = x - U t,
   amplitude u0 exp(-2 nu k^2 t); rho = rho0 (the pressure's rho0 u0^2 / 4 term
   included). */
static int tg_init(fluid *fl, double rho0, double u0, double U) {
    int N = fl->g.nx, x, y;
    double k = 2 * PI / N;
    for (y = 0; y < N; ++y)
        for (x = 0; x < N; ++x) {
            size_t c = (size_t)x + (size_t)N * y;
            fl->ux[c] = (lbm_real)(U - u0 * cos(k * x) * sin(k * y));
            fl->uy[c] = (lbm_real)(u0 * sin(k * x) * cos(k * y));
            fl->rho[c] = (lbm_real)(rho0 * (1 - 3 * u0 * u0 / 4 * (cos(2 * k * x) + cos(2 * k * y))));
        }
    return lbm_init_equilibrium(&fl->g, fl->rho, fl->ux, fl->uy);
}

/* Largest velocity error against the analytic vortex, relative to u0. */
static double tg_error(fluid *fl, double u0, double U, double t) {
    int N = fl->g.nx, x, y;
    double k = 2 * PI / N, nu = ((double)fl->g.tau - 0.5) / 3, a = u0 * exp(-2 * nu * k * k * t), err = 0;
    lbm_moments(&fl->g, fl->rho, fl->ux, fl->uy);
    for (y = 0; y < N; ++y)
        for (x = 0; x < N; ++x) {
            size_t c = (size_t)x + (size_t)N * y;
            double xs = x - U * t, ex = U - a * cos(k * xs) * sin(k * y), ey = a * sin(k * xs) * cos(k * y);
            double e = hypot(fl->ux[c] - ex, fl->uy[c] - ey);
            if (!(e <= err)) err = e;
        }
    return err / u0;
}

static int f_finite(const lbm_grid *g, size_t n) {
    size_t c;
    lbm_real f[9];
    int i;
    for (c = 0; c < n; ++c) {
        lbm_populations(g, (long)c, f);
        for (i = 0; i < 9; ++i)
            if (!is_finite((double)f[i])) return 0;
    }
    return 1;
}

/* The state (f) as bytes, to check that a failed step left it alone. */
static unsigned char *f_copy(const lbm_grid *g, size_t n) {
    unsigned char *b = malloc(9 * n * sizeof(lbm_real));
    size_t c;
    for (c = 0; c < n; ++c) lbm_populations(g, (long)c, (lbm_real *)(void *)(b + 9 * c * sizeof(lbm_real)));
    return b;
}
static int f_same(const lbm_grid *g, size_t n, const unsigned char *b) {
    size_t c;
    lbm_real f[9];
    for (c = 0; c < n; ++c) {
        lbm_populations(g, (long)c, f);
        if (memcmp(b + 9 * c * sizeof(lbm_real), f, sizeof f)) return 0;
    }
    return 1;
}

/* Runs up to nsteps; on a failed step checks that f and the step counter are
   untouched; returns the status, the steps taken in *done. */
static int run_steps(fluid *fl, int nsteps, int *done, int *untouched) {
    int k, st = LBM_OK;
    *untouched = 1;
    for (k = 0; k < nsteps; ++k) {
        long steps = fl->g.steps;
        unsigned char *b = NULL;
        st = lbm_step(&fl->g);
        if (st != LBM_OK) {
            /* redo the failed step from a copy to compare (the first attempt changed nothing) */
            b = f_copy(&fl->g, fl->n);
            st = lbm_step(&fl->g);
            *untouched = f_same(&fl->g, fl->n, b) && fl->g.steps == steps;
            free(b);
            break;
        }
    }
    *done = k;
    return st;
}

static const char *OPS[2] = {"BGK", "TRT"};

/* tau from 1/2 + 1e-6 to 100, BGK and TRT, on the Taylor-Green vortex (u0 = 0.01)
   at rest and advected at U = 0.1 (Ma 0.17). The error is taken after the vortex's
   e-folding time t_e = 1 / (2 nu k^2) (at most 2000 steps at rest, 640 advected,
   two crossings of the box); the box grows (N = 32 .. 256) until t_e >= 20 tau,
   so that the flow is slow against the relaxation (Navier-Stokes holds). The
   advected runs then go on to 3000 steps, to see whether they stay stable.
   Stated errors (largest |u - u_exact| over u0): 2 % at rest and 5 % advected in
   the hydrodynamic range (tau > 0.51, t_e >= 20 tau: the O(k^2), O(Ma^2) and
   BGK's tau-dependent terms); 25 % for tau <= 0.51, where almost nothing damps
   the error of starting from equilibrium (Re ~ 1e6 at tau = 1/2 + 1e-6); none
   where t_e < 20 tau even at N = 256 (tau = 100: the relaxation is slower than
   the flow, not Navier-Stokes). Every run that goes on must keep its mass to
   1e-12 and never exceed its initial speed by more than 1 %; a run that stops
   must give LBM_ERR_UNSTABLE or LBM_ERR_NON_FINITE with the state untouched. */
static void test_lbm_tau(void) {
    static const double TAU[8] = {0.500001, 0.501, 0.51, 0.6, 1, 3, 10, 100};
    int t, op, adv;
    for (adv = 0; adv < 2; ++adv)
        for (op = 0; op < 2; ++op)
            for (t = 0; t < 8; ++t) {
                fluid fl;
                double nu = (TAU[t] - 0.5) / 3, U = adv ? 0.1 : 0, err = 0, k, tl, m0, bound, umax = 0;
                int N = 32, T, total, st, done = 0, untouched = 1, ok_mass, ok_speed;
                char name[96], extra[200];
                lbm_stats ss;
                while (N < (adv ? 32 : 256) && 1 / (2 * nu * pow(2 * PI / N, 2)) < 20 * TAU[t]) N *= 2;
                k = 2 * PI / N;
                tl = 1 / (2 * nu * k * k);
                T = tl < 2000 ? (int)ceil(tl) : 2000;
                if (adv && T > 640) T = 640;
                total = adv ? 3000 : T;
                bound = tl < 20 * TAU[t] ? HUGE_VAL : TAU[t] <= 0.51 ? 0.25 : adv ? 0.05 : 0.02;
                fluid_alloc(&fl, N, N, 0);
                fl.g.collision = op ? LBM_TRT : LBM_BGK;
                fl.g.tau = (lbm_real)TAU[t];
                tg_init(&fl, 1, 0.01, U);
                m0 = fluid_mass(&fl.g);
                st = run_steps(&fl, T, &done, &untouched);
                if (st == LBM_OK) err = tg_error(&fl, 0.01, U, T);
                while (st == LBM_OK && done < total) {
                    int more;
                    st = run_steps(&fl, 100 < total - done ? 100 : total - done, &more, &untouched);
                    done += more;
                    lbm_get_stats(&fl.g, &ss);
                    if (!(ss.u_max <= umax)) umax = ss.u_max;
                }
                lbm_get_stats(&fl.g, &ss);
                if (!(ss.u_max <= umax)) umax = ss.u_max;
                ok_mass = fabs(fluid_mass(&fl.g) - m0) <= 1e-12 * m0;
                ok_speed = umax <= 1.01 * (U + 0.01);
                snprintf(name, sizeof name, "%s tau = %g, Taylor-Green%s", OPS[op], TAU[t], adv ? " at Ma 0.17" : "");
                if (st == LBM_OK) {
                    CHECK(err <= bound, "%s: error %.3g of u0 after %d steps (N = %d), bound %.3g", name, err, T, N, bound);
                    CHECK(f_finite(&fl.g, fl.n) && ok_mass && ok_speed, "%s: finite %d, mass kept %d, speed %.3g",
                          name, f_finite(&fl.g, fl.n), ok_mass, umax);
                    if (bound < HUGE_VAL)
                        snprintf(extra, sizeof extra, "ok on %d^2: within %.1e u0 of the decay at %d steps (bound %.2g)%s", N,
                                 err, T, bound, adv ? ", stable to 3000" : "");
                    else
                        snprintf(extra, sizeof extra,
                                 "ok on %d^2, stable, mass kept; not Navier-Stokes (decay time %.0f < 20 tau): %.0f%% off", N,
                                 tl, 100 * err);
                } else {
                    CHECK((st == LBM_ERR_UNSTABLE || st == LBM_ERR_NON_FINITE) && untouched, "%s: %s", name,
                          lbm_status_message(st));
                    snprintf(extra, sizeof extra, "%s at step %d (%s), state as before that step", lbm_name(st), done + 1,
                             T < done + 1 ? "after the accurate phase" : "in the accurate phase");
                    if (T < done + 1)
                        snprintf(extra + strlen(extra), sizeof extra - strlen(extra), "; at %d steps within %.1e u0", T, err);
                }
                printf("extreme: %-44s -> %s\n", name, extra);
                fluid_free(&fl);
            }
    {   /* at and one ulp above 1/2, and not finite */
        static const double BAD[4] = {0.5, 0.49, NAN, HUGE_VAL};
        int k, st, done, untouched;
        for (op = 0; op < 2; ++op) {
            fluid fl;
            unsigned char *b;
            int refused = 1;
            fluid_alloc(&fl, 16, 16, 0);
            fl.g.collision = op;
            tg_init(&fl, 1, 0.01, 0);
            b = f_copy(&fl.g, fl.n);
            for (k = 0; k < 4; ++k) {
                fl.g.tau = (lbm_real)BAD[k];
                st = lbm_step(&fl.g);
                refused &= st == LBM_ERR_BAD_TAU && lbm_check(&fl.g, NULL) == LBM_ERR_BAD_TAU && f_same(&fl.g, fl.n, b);
            }
            if (op) {
                fl.g.tau = 0.8; fl.g.magic = 0;
                refused &= lbm_step(&fl.g) == LBM_ERR_BAD_TAU && f_same(&fl.g, fl.n, b);
                fl.g.magic = (lbm_real)0.25;
            }
            CHECK(refused, "%s: tau <= 1/2 or not finite refused", OPS[op]);
            printf("extreme: %-44s -> LBM_ERR_BAD_TAU from lbm_step and lbm_check, state untouched\n",
                   op ? "TRT tau = 1/2, 0.49, NaN, inf; magic 0" : "BGK tau = 1/2, 0.49, NaN, inf");
            fl.g.tau = (lbm_real)nextafter(0.5, 1.0);
            st = run_steps(&fl, 200, &done, &untouched);
            CHECK(st == LBM_OK ? f_finite(&fl.g, fl.n) && tg_error(&fl, 0.01, 0, 200) <= 0.25
                               : (st == LBM_ERR_UNSTABLE || st == LBM_ERR_NON_FINITE) && untouched,
                  "%s tau = 1/2 + 1 ulp: %s", OPS[op], lbm_status_message(st));
            if (st == LBM_OK)
                printf("extreme: %-44s -> ok, 200 steps on 16^2, within %.1e u0 of the (undamped) vortex\n",
                       op ? "TRT tau = 1/2 + 1 ulp (nu = 4e-17)" : "BGK tau = 1/2 + 1 ulp (nu = 4e-17)",
                       tg_error(&fl, 0.01, 0, 200));
            else
                printf("extreme: %-44s -> %s at step %d, state untouched\n",
                       op ? "TRT tau = 1/2 + 1 ulp (nu = 4e-17)" : "BGK tau = 1/2 + 1 ulp (nu = 4e-17)", lbm_name(st),
                       done + 1);
            free(b);
            fluid_free(&fl);
        }
    }
}

/* Mach number from 0.017 to 1.04: Taylor-Green at rest (tau = 0.8, N = 32), to
   its e-folding time (130 steps). lbm_get_stats must report the initial Mach
   number u0 / c_s exactly (to 1e-12); the decay error is stated as 1 % + Ma^2 / 2
   of u0 (the D2Q9 equilibrium's O(Ma^2) compressibility and cubic-defect
   terms), or the step's status. */
static void test_lbm_mach(void) {
    static const double U0[8] = {0.01, 0.05, 0.1, 0.17, 0.2887, 0.4, 0.5, 0.6};
    int op, m;
    for (op = 0; op < 2; ++op)
        for (m = 0; m < 8; ++m) {
            fluid fl;
            lbm_stats s0, s1;
            double ma = U0[m] * sqrt(3.0), bound = 0.01 + 0.5 * ma * ma, err = 0;
            int st, done, untouched;
            char name[80];
            fluid_alloc(&fl, 32, 32, 0);
            fl.g.collision = op ? LBM_TRT : LBM_BGK;
            fl.g.tau = 0.8;
            tg_init(&fl, 1, U0[m], 0);
            lbm_get_stats(&fl.g, &s0);
            CHECK(fabs(s0.mach - ma) <= 1e-12 * ma, "Ma %.3g: lbm_get_stats reports %.17g", ma, s0.mach);
            CHECK(lbm_check(&fl.g, NULL) == LBM_OK, "Ma %.3g: lbm_check", ma);
            st = run_steps(&fl, 130, &done, &untouched);
            lbm_get_stats(&fl.g, &s1);
            snprintf(name, sizeof name, "%s Taylor-Green, u0 = %g (Ma %.2f)", OPS[op], U0[m], ma);
            if (st == LBM_OK) {
                err = tg_error(&fl, U0[m], 0, 130);
                CHECK(err <= bound && f_finite(&fl.g, fl.n), "%s: error %.3g of u0 > %.3g", name, err, bound);
                printf("extreme: %-44s -> ok, lbm_check ok, lbm_get_stats Ma %.3f at start; within %.1e u0 of the decay "
                       "(bound %.1e)\n", name, s0.mach, err, bound);
            } else {
                CHECK((st == LBM_ERR_UNSTABLE || st == LBM_ERR_NON_FINITE) && untouched, "%s: %s", name,
                      lbm_status_message(st));
                printf("extreme: %-44s -> %s at step %d (lbm_get_stats Ma %.3f at start, %.3f before it), state untouched\n",
                       name, lbm_name(st), done + 1, s0.mach, s1.mach);
            }
            fluid_free(&fl);
        }
}

/* Density from 1e-300 to 1e308: the scheme is homogeneous in rho, so the velocity
   field must be the one at rho = 1 (to 1e-12 of u0); zero, negative, subnormal
   (its equilibrium rounds to nothing) and NaN densities are refused by
   lbm_init_equilibrium with the state untouched. */
static void test_lbm_density(void) {
    static const double RHO[6] = {1e-300, 1e-150, 1e-10, 1e10, 1e150, 1e305};
    fluid ref, fl;
    int k, st, done, untouched;
    lbm_real *u_ref;
    fluid_alloc(&ref, 16, 16, 0);
    ref.g.tau = 0.8;
    tg_init(&ref, 1, 0.05, 0);
    run_steps(&ref, 50, &done, &untouched);
    lbm_moments(&ref.g, ref.rho, ref.ux, ref.uy);
    u_ref = ref.ux;
    for (k = 0; k < 6; ++k) {
        double dev = 0, m0;
        size_t c;
        char name[64];
        fluid_alloc(&fl, 16, 16, 0);
        fl.g.tau = 0.8;
        tg_init(&fl, RHO[k], 0.05, 0);
        m0 = fluid_mass(&fl.g);
        st = run_steps(&fl, 50, &done, &untouched);
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (c = 0; c < fl.n; ++c) {
            double d = fabs((double)fl.ux[c] - u_ref[c]) / 0.05;
            if (!(d <= dev)) dev = d;
        }
        snprintf(name, sizeof name, "BGK Taylor-Green at density %g", RHO[k]);
        CHECK(st == LBM_OK && dev <= 1e-12 && fabs(fluid_mass(&fl.g) - m0) <= 1e-12 * m0, "%s: %s, velocity off by %.3g",
              name, lbm_status_message(st), dev);
        printf("extreme: %-44s -> %s, velocity field that of density 1 to %.1e u0, mass kept\n", name, lbm_name(st), dev);
        fluid_free(&fl);
    }
    {   /* 1e308 per cell: the step is fine, but the total mass of 256 cells exceeds DBL_MAX */
        double dev = 0, m;
        size_t c;
        fluid_alloc(&fl, 16, 16, 0);
        fl.g.tau = 0.8;
        tg_init(&fl, 1e308, 0.05, 0);
        st = run_steps(&fl, 50, &done, &untouched);
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (c = 0; c < fl.n; ++c) {
            double d = fabs((double)fl.ux[c] - u_ref[c]) / 0.05;
            if (!(d <= dev)) dev = d;
        }
        m = fluid_mass(&fl.g);
        {
            lbm_stats ss;
            lbm_get_stats(&fl.g, &ss);
            CHECK(st == LBM_OK && dev <= 1e-12 && f_finite(&fl.g, fl.n), "density 1e308: %s, off by %.3g",
                  lbm_status_message(st), dev);
            /* the total overflows: +inf is the honest answer, NaN is not */
            CHECK(m == HUGE_VAL && ss.mass == HUGE_VAL, "density 1e308: lbm_get_stats mass %g (want inf)", ss.mass);
            printf("extreme: %-44s -> %s, velocity field that of density 1 to %.1e u0; total mass 256 x 1e308 > DBL_MAX: "
                   "lbm_get_stats mass = %g\n", "BGK Taylor-Green at density 1e308", lbm_name(st), dev, ss.mass);
        }
        fluid_free(&fl);
    }
    {
        static const double BAD[4] = {0, -1, 4.9406564584124654e-324, NAN};
        static const char *const NAMES[4] = {"0", "-1", "4.9e-324 (subnormal)", "NaN"};
        for (k = 0; k < 4; ++k) {
            char name[64];
            unsigned char *b;
            fluid_alloc(&fl, 16, 16, 0);
            fl.g.tau = 0.8;
            tg_init(&fl, 1, 0.05, 0);
            b = f_copy(&fl.g, fl.n);
            st = tg_init(&fl, BAD[k], 0.05, 0);
            snprintf(name, sizeof name, "BGK Taylor-Green at density %s", NAMES[k]);
            CHECK((k == 3 ? st == LBM_ERR_NON_FINITE : st == LBM_ERR_INVALID_ARGUMENT) && f_same(&fl.g, fl.n, b),
                  "%s: %s", name, lbm_status_message(st));
            printf("extreme: %-44s -> %s from lbm_init_equilibrium, state untouched\n", name, lbm_name(st));
            free(b);
            fluid_free(&fl);
        }
    }
    fluid_free(&ref);
}

/* Grids of one cell and of none; a uniform force on a 1 x 1 grid and on an 8 x 8
   box: rho u = (n - 1/2) F after n steps (Guo: the collision adds F to the
   momentum each step; lbm_moments reports sum c f - F/2), exactly. */
static int accel_done;
static double accel_case(int nx, int ny, int op, double F, int n, int *st, int *untouched) {
    fluid fl;
    int done;
    double dev = 0;
    size_t c;
    fluid_alloc(&fl, nx, ny, 0);
    fl.g.collision = op;
    fl.g.tau = 0.8;
    fl.g.force[0] = (lbm_real)F;
    lbm_init_uniform(&fl.g, 1, 0, 0);
    *st = run_steps(&fl, n, &done, untouched);
    lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
    for (c = 0; c < fl.n; ++c) {
        double d = fabs(fl.ux[c] - (done - 0.5) * F) / fabs((done - 0.5) * F);
        if (!(d <= dev)) dev = d;
        d = fabs(fl.rho[c] - 1);
        if (!(d <= dev)) dev = d;
    }
    if (done == 0) dev = 0;
    accel_done = done;
    fluid_free(&fl);
    return dev;
}

static void test_lbm_tiny_grids(void) {
    lbm_grid g = lbm_default_grid();
    lbm_stats s;
    lbm_real buf[64];
    int st, un, op;
    double dev;
    for (op = 0; op < 2; ++op) {
        dev = accel_case(1, 1, op, 1e-5, 100, &st, &un);
        CHECK(st == LBM_OK && dev <= 1e-12, "1 x 1 %s: %s, off by %.3g", OPS[op], lbm_status_message(st), dev);
        printf("extreme: %-44s -> %s, u = (n - 1/2) F / rho to %.0e, rho = 1\n",
               op ? "1 x 1 grid, TRT, force 1e-5, 100 steps" : "1 x 1 grid, BGK, force 1e-5, 100 steps", lbm_name(st),
               dev > 1e-16 ? dev : 1e-16);
    }
    g.work = buf;
    g.work_bytes = sizeof buf;
    st = lbm_attach(&g, 0, 8, NULL);
    CHECK(st == LBM_ERR_INVALID_ARGUMENT && lbm_work_bytes(0, 8) == 0 && lbm_cells(-1, 5) == 0 &&
          lbm_cells(2147483647, 2147483647) == 0 && lbm_work_bytes(2147483647, 2147483647) == 0, "0 cells: %s",
          lbm_status_message(st));
    printf("extreme: %-44s -> %s from lbm_attach; lbm_cells, lbm_work_bytes = 0 (also for -1 and INT_MAX^2)\n",
           "grid of 0 x 8 cells", lbm_name(st));
    st = lbm_step(&g);
    CHECK(st == LBM_ERR_INVALID_ARGUMENT && lbm_get_stats(&g, &s) == LBM_ERR_INVALID_ARGUMENT && s.mach == 0 &&
          fluid_mass(&g) == 0 && lbm_check(&g, NULL) == LBM_ERR_INVALID_ARGUMENT, "empty grid step: %s",
          lbm_status_message(st));
    printf("extreme: %-44s -> %s from lbm_step, lbm_check, lbm_get_stats (stats zeroed, mass 0)\n",
           "grid with no cells", lbm_name(st));
    {   /* a 1 x 1 grid with a Zou-He edge */
        fluid fl;
        fluid_alloc(&fl, 1, 1, 0);
        fl.g.left.kind = fl.g.right.kind = LBM_EDGE_PRESSURE;
        lbm_init_uniform(&fl.g, 1, 0, 0);
        st = lbm_step(&fl.g);
        CHECK(st == LBM_ERR_BAD_EDGE, "1 x 1 with pressure edges: %s", lbm_status_message(st));
        printf("extreme: %-44s -> %s\n", "1 x 1 grid with pressure edges", lbm_name(st));
        fluid_free(&fl);
    }
}

static void test_lbm_forcing(void) {
    static const double F[5] = {1e-300, 1e-3, 1e10, 1e200, 1e300};
    int k, st, un;
    char name[64];
    for (k = 0; k < 5; ++k) {
        int n = k == 1 ? 2000 : 20;
        double dev = accel_case(8, 8, LBM_TRT, F[k], n, &st, &un);
        snprintf(name, sizeof name, "8 x 8 box, TRT, force %g, %d steps", F[k], n);
        if (st == LBM_OK && k == 0) {
            /* populations of order 1/9 cannot hold a momentum of 1e-299: it rounds away; the
               stated error is absolute, n eps rho */
            double abs_err = dev * (n - 0.5) * F[k];
            CHECK(abs_err <= n * DBL_EPSILON, "%s: absolute error %.3g", name, abs_err);
            printf("extreme: %-44s -> ok, the force rounds away (u off by %.0e absolute, below n eps rho), finite\n", name,
                   abs_err);
        } else if (st == LBM_OK) {
            CHECK(dev <= 1e-12, "%s: off by %.3g", name, dev);
            printf("extreme: %-44s -> ok, u = (n - 1/2) F / rho to %.0e%s\n", name, dev > 1e-16 ? dev : 1e-16,
                   k == 1 ? " (u = 2, Ma 3.5: no status; lbm_get_stats reports the Mach number)" : "");
        } else {
            CHECK((st == LBM_ERR_NON_FINITE || st == LBM_ERR_UNSTABLE) && un, "%s: %s", name, lbm_status_message(st));
            printf("extreme: %-44s -> %s at step %d, state untouched\n", name, lbm_name(st), accel_done + 1);
        }
    }
    {
        fluid fl;
        unsigned char *b;
        fluid_alloc(&fl, 8, 8, 0);
        lbm_init_uniform(&fl.g, 1, 0, 0);
        b = f_copy(&fl.g, fl.n);
        fl.g.force[0] = (lbm_real)HUGE_VAL;
        st = lbm_step(&fl.g);
        fl.g.force[0] = (lbm_real)NAN;
        CHECK(st == LBM_ERR_NON_FINITE && lbm_step(&fl.g) == LBM_ERR_NON_FINITE && lbm_check(&fl.g, NULL) == LBM_ERR_NON_FINITE &&
              f_same(&fl.g, fl.n, b), "force inf: %s", lbm_status_message(st));
        printf("extreme: %-44s -> %s from lbm_step and lbm_check, state untouched\n", "force inf or NaN", lbm_name(st));
        free(b);
        fluid_free(&fl);
    }
}

/* A 48 x 18 channel (solid rows 0 and 17), Zou-He velocity inlet on the left at
   ux, pressure rho = 1 on the right, TRT tau = 0.8, 400 steps: the inlet column
   moves at ux exactly, and mass(t) = mass(0) - outflow, to round-off; or a status. */
static void test_lbm_zou_he(void) {
    static const double UX[9] = {0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.999, 1.0, -0.5};
    int k;
    for (k = 0; k < 9; ++k) {
        fluid fl;
        int x, y, st, done, untouched;
        double m0, budget, dev = 0;
        char name[64];
        fluid_alloc(&fl, 48, 18, 1);
        for (x = 0; x < 48; ++x) fl.type[x] = fl.type[x + 48 * 17] = LBM_SOLID;
        fl.g.collision = LBM_TRT;
        fl.g.tau = 0.8;
        fl.g.left.kind = LBM_EDGE_VELOCITY; fl.g.left.ux = (lbm_real)UX[k]; fl.g.left.uy = 0;
        fl.g.right.kind = LBM_EDGE_PRESSURE; fl.g.right.rho = 1;
        lbm_init_uniform(&fl.g, 1, 0, 0);
        m0 = fluid_mass(&fl.g);
        st = run_steps(&fl, 400, &done, &untouched);
        budget = fabs(fluid_mass(&fl.g) - (m0 - fl.g.outflow[0] - fl.g.outflow[1])) / m0;
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (y = 1; y < 17; ++y) {
            double d = fabs(fl.ux[48 * y] - UX[k]);
            if (!(d <= dev)) dev = d;
        }
        snprintf(name, sizeof name, "Zou-He velocity inlet, ux = %g (Ma %.2f)", UX[k], fabs(UX[k]) * sqrt(3.0));
        if (st == LBM_OK) {
            lbm_stats s;
            lbm_get_stats(&fl.g, &s);
            CHECK(budget <= 1e-12 && dev <= 1e-12 && f_finite(&fl.g, fl.n), "%s: budget %.3g, inlet off by %.3g", name,
                  budget, dev);
            printf("extreme: %-44s -> ok, 400 steps, inlet at ux to %.0e, mass budget to %.0e, Ma max %.2f reported\n",
                   name, dev > 1e-16 ? dev : 1e-16, budget > 1e-16 ? budget : 1e-16, s.mach);
        } else {
            CHECK(((st == LBM_ERR_UNSTABLE || st == LBM_ERR_NON_FINITE) && untouched) ||
                  (st == LBM_ERR_BAD_EDGE && done == 0 && fabs(UX[k]) >= 1), "%s: %s", name, lbm_status_message(st));
            printf("extreme: %-44s -> %s at step %d, state untouched\n", name, lbm_name(st), done + 1);
        }
        fluid_free(&fl);
    }
}

/* A 4 x 4 box of porous cells under a uniform force F = 1e-5: with sigma = nu/K,
   the momentum obeys j_{n+1} = j_n (1 - sigma/2)/(1 + sigma/2) + F/(1 + sigma/2)
   (Guo's force with the drag solved implicitly, from lbm.h's doc block), and
   lbm_moments reports u = (j - F/2)/(rho (1 - sigma/2)); Darcy's u = F/(rho sigma)
   in the limit. K from huge (sigma 1e-300) to the smallest allowed (sigma -> 2). */
static void test_lbm_porous(void) {
    static const double SG[4] = {1e-300, 1e-6, 1, 1.999999};
    int k, st, done, untouched;
    for (k = 0; k < 4; ++k) {
        fluid fl;
        double j = 0, sg = SG[k], F = 1e-5, u, dev = 0, bound;
        size_t c;
        int n;
        char name[80];
        fluid_alloc(&fl, 4, 4, 1);
        memset(fl.type, LBM_POROUS, fl.n);
        fl.g.tau = 0.8; fl.g.sigma_all = (lbm_real)sg; fl.g.force[0] = (lbm_real)F;
        lbm_init_uniform(&fl.g, 1, 0, 0);
        st = run_steps(&fl, 200, &done, &untouched);
        for (n = 0; n < done; ++n) j = j * (1 - sg / 2) / (1 + sg / 2) + F / (1 + sg / 2);
        u = (j - F / 2) / (1 - sg / 2);
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (c = 0; c < fl.n; ++c) {
            double d = fabs(fl.ux[c] - u) / u;
            if (!(d <= dev)) dev = d;
        }
        snprintf(name, sizeof name, "porous box, sigma = nu/K = %.7g", sg);
        /* the read-back divides by 1 - sigma/2: it amplifies the rounding of the populations
           (their odd sum ~ rho / 3) by that much; stated: 1e-12 + 10 eps (1/3) / (u (1 - sigma/2)) */
        bound = 1e-12 + 10 * DBL_EPSILON / 3 / (u * (1 - sg / 2));
        CHECK(st == LBM_OK && dev <= bound, "%s: %s, u off by %.3g (bound %.3g)", name, lbm_status_message(st), dev, bound);
        printf("extreme: %-44s -> %s, 200 steps, u = %.4g (%s) to %.0e (bound %.0e)\n", name, lbm_name(st), u,
               sg < 1e-3 ? "free acceleration" : "Darcy F/(rho sigma)", dev > 1e-16 ? dev : 1e-16, bound);
        fluid_free(&fl);
    }
    {   /* permeability 0 and other drags outside [0, 2) */
        static const double BAD[5] = {2, 1e300, HUGE_VAL, NAN, -1};
        static const char *const NAMES[5] = {"2", "1e300 (K -> 0)", "inf (K = 0)", "NaN", "-1"};
        for (k = 0; k < 5; ++k) {
            fluid fl;
            int chk, moments_finite = 1;
            size_t c;
            char name[80];
            fluid_alloc(&fl, 4, 4, 1);
            memset(fl.type, LBM_POROUS, fl.n);
            fl.g.tau = 0.8; fl.g.sigma_all = (lbm_real)BAD[k]; fl.g.force[0] = (lbm_real)1e-5;
            lbm_init_uniform(&fl.g, 1, 0, 0);
            chk = lbm_check(&fl.g, NULL);
            st = run_steps(&fl, 100, &done, &untouched);
            lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
            for (c = 0; c < fl.n; ++c) moments_finite &= is_finite(fl.ux[c]) && is_finite(fl.rho[c]);
            snprintf(name, sizeof name, "porous box, sigma = %s", NAMES[k]);
            CHECK(chk == LBM_ERR_BAD_CELL_TYPE, "%s: lbm_check %s", name, lbm_status_message(chk));
            /* lbm_step does not run lbm_check, but must not hand back NaN under OK:
               a drag outside [0, 2) makes the step (or its read-back) divide by zero or grow */
            CHECK(st != LBM_OK ? untouched : moments_finite, "%s: lbm_step %s after %d steps, lbm_moments finite %d",
                  name, lbm_status_message(st), done, moments_finite);
            printf("extreme: %-44s -> lbm_check %s; lbm_step %s%s%s\n", name, lbm_name(chk), lbm_name(st),
                   st ? " at the first step, state untouched" : " for 100 steps",
                   st ? "" : moments_finite ? ", moments finite" : ", lbm_moments NOT finite");
            fluid_free(&fl);
        }
    }
}

/* PSM disks: radius 0, larger than the box, outside the box, negative. */
static void test_lbm_psm(void) {
    enum { N = 32 };
    fluid fl;
    static lbm_real frac[N * N], frac2[N * N];
    static int owner[N * N];
    lbm_real x[1], y[1], r[1], vx[1] = {(lbm_real)0.01}, vy[1] = {0}, fx[1], fy[1], tq[1];
    lbm_disks d = lbm_default_disks();
    int st, done, untouched, k, npartial;
    size_t c;
    d.n = 1; d.x = x; d.y = y; d.r = r; d.vx = vx; d.vy = vy; d.fx = fx; d.fy = fy; d.torque = tq;
    /* radius 0 */
    fluid_alloc(&fl, N, N, 1);
    fl.g.collision = LBM_TRT; fl.g.tau = 0.8;
    lbm_init_uniform(&fl.g, 1, 0, 0);
    x[0] = 16; y[0] = 16; r[0] = 0;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    for (c = 0, npartial = 0; c < fl.n; ++c) npartial += fl.type[c] == LBM_PARTIAL;
    if (st == LBM_OK) st = run_steps(&fl, 10, &done, &untouched);
    CHECK(st == LBM_OK && npartial == 0 && fx[0] == 0 && fy[0] == 0 && tq[0] == 0, "radius 0: %s, %d cells", lbm_status_message(st), npartial);
    printf("extreme: %-44s -> %s, no cell covered, force and torque 0 exactly\n", "PSM disk of radius 0", lbm_name(st));
    fluid_free(&fl);
    /* radius 3 x the box: every cell fully covered; the fluid takes the disk's velocity */
    fluid_alloc(&fl, N, N, 1);
    fl.g.collision = LBM_TRT; fl.g.tau = 0.8;
    lbm_init_uniform(&fl.g, 1, 0, 0);
    r[0] = 3 * N;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    {
        int all = 1;
        double px0 = 0, px1 = 0, fsum = 0, dev = 0;
        for (c = 0; c < fl.n; ++c) all &= fl.type[c] == LBM_PARTIAL && frac[c] == 1;
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (c = 0; c < fl.n; ++c) px0 += fl.rho[c] * fl.ux[c];
        for (k = 0; k < 20 && st == LBM_OK; ++k) {
            st = lbm_step(&fl.g);
            fsum += fx[0];
        }
        lbm_moments(&fl.g, fl.rho, fl.ux, fl.uy);
        for (c = 0; c < fl.n; ++c) {
            px1 += fl.rho[c] * fl.ux[c];
            if (!(fabs(fl.ux[c] - 0.01) <= dev)) dev = fabs(fl.ux[c] - 0.01);
            if (!(fabs(fl.uy[c]) <= dev)) dev = fabs(fl.uy[c]);
        }
        CHECK(st == LBM_OK && all && dev <= 1e-12 && fabs(fsum + (px1 - px0)) <= 1e-12,
              "radius 3 N: %s, all %d, u off by %.3g, momentum %.3g", lbm_status_message(st), all, dev, fsum + px1 - px0);
        printf("extreme: %-44s -> %s, every cell covered (fraction 1), fluid at the disk's velocity to %.0e, "
               "momentum fluid + disk kept to %.0e\n", "PSM disk of radius 3 x the box", lbm_name(st),
               dev > 1e-16 ? dev : 1e-16, fabs(fsum + px1 - px0) > 1e-16 ? fabs(fsum + px1 - px0) : 1e-16);
    }
    fluid_free(&fl);
    /* a disk far outside a periodic box wraps in: the same cells as its image */
    fluid_alloc(&fl, N, N, 1);
    r[0] = 5; x[0] = 14; y[0] = 9;
    lbm_psm_map(&fl.g, &d, fl.type, frac2, owner);
    x[0] = 14 - 10 * N; y[0] = 9 + 7 * N;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    {
        double area = 0;
        for (c = 0; c < fl.n; ++c) area += frac[c];
        CHECK(st == LBM_OK && memcmp(frac, frac2, sizeof frac) == 0 && fabs(area - PI * 25) <= 1e-2 * PI * 25,
              "disk outside a periodic box: %s, area %g", lbm_status_message(st), area);
        printf("extreme: %-44s -> %s, wraps in: the same fractions as its image (area %.2f vs pi R^2 = %.2f)\n",
               "PSM disk at (-10 N, 7 N), periodic box", lbm_name(st), area, PI * 25);
    }
    fluid_free(&fl);
    /* ... but not through open x edges */
    fluid_alloc(&fl, N, N, 1);
    fl.g.left.kind = fl.g.right.kind = LBM_EDGE_PRESSURE;
    x[0] = -10; y[0] = 16;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    for (c = 0, npartial = 0; c < fl.n; ++c) npartial += fl.type[c] == LBM_PARTIAL;
    CHECK(st == LBM_OK && npartial == 0, "disk left of an open box: %s, %d cells", lbm_status_message(st), npartial);
    printf("extreme: %-44s -> %s, no cell covered\n", "PSM disk at x = -2 R, open x edges", lbm_name(st));
    fluid_free(&fl);
    /* a radius of 1e12 (every cell covered) and a centre at x = 1e12 (periodic: the image
       at x mod N = 0): lbm_psm_map visits one period at most and converts nothing out of
       the range of int */
    fluid_alloc(&fl, N, N, 1);
    x[0] = 16; y[0] = 16; r[0] = 1e12;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    {
        int all = 1;
        for (c = 0; c < fl.n; ++c) all &= fl.type[c] == LBM_PARTIAL && frac[c] == 1;
        CHECK(st == LBM_OK && all, "radius 1e12: %s, all covered %d", lbm_status_message(st), all);
        printf("extreme: %-44s -> %s, every cell covered (fraction 1)\n", "PSM disk of radius 1e12", lbm_name(st));
    }
    r[0] = 5; x[0] = 0; y[0] = 9;
    lbm_psm_map(&fl.g, &d, fl.type, frac2, owner);
    x[0] = 1e12;
    st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
    CHECK(st == LBM_OK && memcmp(frac, frac2, sizeof frac) == 0, "centre at 1e12: %s", lbm_status_message(st));
    printf("extreme: %-44s -> %s, the same fractions as its image at x = 0\n", "PSM disk at x = 1e12, periodic box",
           lbm_name(st));
    fluid_free(&fl);
    /* negative and NaN radii */
    for (k = 0; k < 2; ++k) {
        unsigned char before[N * N];
        fluid_alloc(&fl, N, N, 1);
        x[0] = 16; y[0] = 16; r[0] = k ? NAN : -1;
        fl.type[5] = LBM_SOLID;
        memcpy(before, fl.type, sizeof before);
        st = lbm_psm_map(&fl.g, &d, fl.type, frac, owner);
        CHECK(st != LBM_OK && memcmp(before, fl.type, sizeof before) == 0 && fl.g.disks == NULL,
              "radius %g: %s", r[0], lbm_status_message(st));
        /* the status must say what is wrong: a negative radius is not "NaN or infinite" */
        CHECK(k == 1 ? st == LBM_ERR_NON_FINITE : st == LBM_ERR_INVALID_ARGUMENT, "radius %g: %s", r[0],
              lbm_status_message(st));
        printf("extreme: %-44s -> %s, nothing changed\n", k ? "PSM disk of radius NaN" : "PSM disk of radius -1",
               lbm_name(st));
        fluid_free(&fl);
    }
}

int main(void) {
    RUN(test_dem_time_steps_sample);
    RUN(test_dem_time_steps_pair);
    RUN(test_dem_overlap);
    RUN(test_dem_tiny_systems);
    RUN(test_dem_scales);
    RUN(test_dem_friction);
    RUN(test_dem_restitution);
    RUN(test_dem_bad_params);
    RUN(test_lbm_tau);
    RUN(test_lbm_mach);
    RUN(test_lbm_density);
    RUN(test_lbm_tiny_grids);
    RUN(test_lbm_forcing);
    RUN(test_lbm_zou_he);
    RUN(test_lbm_porous);
    RUN(test_lbm_psm);
    return check_summary();
}
