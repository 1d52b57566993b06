/* fuzz_api.c - libFuzzer target over the public API of coaldiff.h, dem.h and lbm.h.
 *
 *   make fuzz                      (both targets, 60 s each; FUZZ_TIME=600 for longer)
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -I. \
 *         tests/fuzz_api.c -o /tmp/fuzz_api -lm
 *   /tmp/fuzz_api -max_total_time=600 -timeout=10 CORPUS_DIR
 *   /tmp/fuzz_api FILE             replays one input (the regression inputs in
 *                                  tests/fuzz_api_cases/ replay like this)
 *   FUZZ_API_TRACE=1 /tmp/fuzz_api FILE   prints every call and its status
 *
 * The first byte picks a part of the API, the following bytes the sizes, the
 * arrays (ordinary values most of the time; NaN, infinities, denormals, huge
 * values, out-of-range indices, roles, flags and cell types some of the time),
 * the parameters and then a sequence of calls with their arguments:
 *   0 diffusion   cd_check, cd_prepare, cd_stable_dt, cd_step and cd_advance with
 *                 every method (and a bad one), cd_get_stats, cd_surface_from_
 *                 coordination, cd_expose_surface, cd_open_links; the host changing
 *                 arrays, settings, counts and work blocks between calls
 *   1 mechanics   dem_check(_unbonded), dem_bonds_init, dem_prepare, dem_step (runs of
 *                 steps), dem_critical_dt, dem_get_stats, dem_bond_state_of, the
 *                 builders (hex, disc, random pack); the host changing things between
 *   2 gas         lbm_attach, lbm_init_uniform / _equilibrium, lbm_check, lbm_psm_map,
 *                 lbm_step, lbm_add_mass, lbm_release(_capacity), lbm_sample,
 *                 lbm_hood_bytes, lbm_sample_keep, lbm_release_kept (against
 *                 lbm_release, bit for bit, while no host write came between),
 *                 lbm_cover_cell, lbm_moments, lbm_obstacle_forces, lbm_get_stats,
 *                 lbm_units_check; the host changing things between. With the first
 *                 byte >= 128 (128, 135, ...: still part 2; from 192 on, 198, 205, ...,
 *                 grids up to 24 x 24 instead of 10 x 10) also lbm_psm_track_bytes and
 *                 lbm_psm_update, the disks moved between calls (mostly by 1e-6 .. 1/16
 *                 of a cell; onto a sub-cell centre ((2m + 1)/16) or within 1e-15 ..
 *                 4e-7 of one; a box at a period's locality threshold, ceil(X + R) -
 *                 floor(X - R) + 3 = n; far, by periods, by an ulp, a new radius), the
 *                 host turning cells solid or back (type writes, lbm_cover_cell), its
 *                 block new (zero-filled or not, longer, short, at offset 8), missing,
 *                 short or misaligned for a call, and the grid attached at another size,
 *                 other frac / owner arrays, periodic axes on and off, both psm_area
 *                 values, the disk count changed; and lbm_ibb_map(_capacity) with its
 *                 own owner array (links' arrays exact, short, longer or missing), with
 *                 steps on its links between moves
 *   3 cells       cd_cells_pairs, cd_cells_compute, cd_cells_cell, cd_cells_links,
 *                 cd_cells_boundary, cd_cells_opening (2D and 3D)
 *   4 analytic    Crank's and Bessel's functions of coaldiff.h
 *   5 gas 3D      lbm_attach3d, lbm_init_uniform3d / _equilibrium3d, lbm_check3d,
 *                 lbm_psm_map3d, lbm_step3d, lbm_add_mass3d, lbm_release3d
 *                 (_capacity3d), lbm_sample3d, lbm_cover_cell3d, lbm_moments3d,
 *                 lbm_get_stats3d, lbm_(set_)populations3d; the host changing faces,
 *                 parameters, types, spheres and populations between
 *   6 mechanics 3D dem_check(_unbonded)3d, dem_bonds_init3d, dem_prepare3d,
 *                 dem_step3d (runs of steps), dem_critical_dt3d, dem_get_stats3d,
 *                 dem_bond_state_of3d, the builders (dem_core_lattice3d,
 *                 dem_lattice_counts3d / _build3d, dem_cut_cylinder3d); the host
 *                 changing things between
 * What is asserted (abort, so libFuzzer records the input):
 *   - no crash, no sanitizer report (ASan, UBSan with -fno-sanitize-recover=all);
 *   - a call that returns a status other than OK leaves the caller's arrays and
 *     the budgets byte-identical (each is copied before the call and compared
 *     after; the LBM populations as lbm_populations(3d) reads them, since a step
 *     may bring the layout up to date before it fails), with the exceptions the
 *     headers document: dem_step's "after moving"
 *     statuses (the step is taken and kept for inspection), dem_prepare after
 *     dem_check passed, cd_advance(CD_EULER) after its first sub-step, the
 *     count-needed outputs of the capacity statuses, lbm_get_stats' zeroed output,
 *     lbm_sample's and lbm_sample3d's zeroed output on LBM_ERR_NON_FINITE;
 *   - an OK lbm_psm_update leaves type, frac and owner byte for byte as lbm_psm_map
 *     gives them from scratch on copies of the types it was given (the grid's views
 *     set); a refused one changes nothing of the caller's, its block included (the
 *     block is zeroed after lbm_psm_map or a write of frac / owner, as its doc asks);
 *   - an OK lbm_ibb_map leaves each cell it owns LBM_SOLID with its centre inside its
 *     disk (the first disk covering it), no LBM_FLUID cell with its centre inside a
 *     disk, the other cells' types alone; each link from a fluid-like cell into a
 *     cell its disk owns with the wall at q on the circle, in the documented order,
 *     every cut link listed (disks narrower than half a period); finite populations,
 *     a finite ibb_mass that took the mass the covered and refilled cells moved
 *     (populations below 1/100 of the largest real, as for lbm_step);
 *   - an OK step (cd_step, cd_advance, dem_step, lbm_step) leaves a finite state
 *     and finite budgets, and for coaldiff held + released - rounding unchanged
 *     to round-off; an OK read-back or builder writes finite values;
 *   - the checks (cd_check, dem_check, lbm_check) and read-backs write nothing
 *     of the caller's;
 *   - Crank's functions return NaN for a NaN argument and only then (the
 *     sphere's: NaN for tau < 0, rho outside [0, 1]).
 * Arrays are allocated at their exact length, so that ASan sees a read one past.
 * Builds with any CD_REAL / DEM_REAL / LBM_REAL (double by default). */
#include "coaldiff.h"
#include "dem.h"
#include "lbm.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- input ------------------------------------------------------------------------ */

typedef struct fz_in {
    const uint8_t *d;
    size_t n, k;
} fz_in;

static unsigned fz_u8(fz_in *in) { return in->k < in->n ? in->d[in->k++] : 0u; }
static unsigned fz_u16(fz_in *in) {
    unsigned a = fz_u8(in);
    return a | (fz_u8(in) << 8);
}
static int fz_more(const fz_in *in) { return in->k < in->n; }
static int fz_pick(fz_in *in, int n) { return n > 0 ? (int)(fz_u8(in) % (unsigned)n) : 0; }
static int fz_int(fz_in *in, int lo, int hi) { return lo + (int)(fz_u16(in) % (unsigned)(hi - lo + 1)); }
static int fz_chance(fz_in *in, int in256) { return (int)fz_u8(in) < in256; }

static const double fz_special[] = {
    0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-3, 1e3, 1e-300, -1e-300, 4.9406564584124654e-324,
    2.2250738585072014e-308, 1e300, -1e300, DBL_MAX, -DBL_MAX, HUGE_VAL, -HUGE_VAL, (double)NAN, 1.4e-45,
    1.1754943508222875e-38, 3.4028234663852886e38, 3.5e38, 1e38, 1e-38, 1e6, 1e9, 1e12, 1e-12, 1e15,
    2147483648.0, 1e154, 1e-154, 1e200, 9.007199254740992e15, -1e9};
#define FZ_NSPECIAL ((unsigned)(sizeof fz_special / sizeof fz_special[0]))

/* An ordinary value in [lo, hi] three times in four, else a special one or raw bits. */
static double fz_num(fz_in *in, double lo, double hi) {
    unsigned b = fz_u8(in);
    if (b < 192) return lo + (hi - lo) * ((double)fz_u16(in) / 65535.0);
    if (b < 250) return fz_special[b % FZ_NSPECIAL];
    {
        uint64_t u = 0;
        double v;
        int k;
        for (k = 0; k < 8; ++k) u |= (uint64_t)fz_u8(in) << (8 * k);
        memcpy(&v, &u, sizeof v);
        return v;
    }
}

/* An index, in [0, n) most of the time, else just outside or far outside. */
static int fz_index(fz_in *in, int n) {
    static const int far[] = {-1, -2, INT_MIN, INT_MAX, 1 << 20};
    unsigned b = fz_u8(in);
    if (b < 232 && n > 0) return (int)(fz_u8(in) % (unsigned)n);
    if (b < 244) return n + (int)(b % 3);
    return far[b % 5];
}

/* A double as a value of a narrower real type: beyond its range, infinite (the cast
   itself would be undefined). */
static double fz_fit(double v, size_t size) {
    if (size < sizeof(double) && v == v) {
        if (v > FLT_MAX) return HUGE_VAL;
        if (v < -FLT_MAX) return -HUGE_VAL;
    }
    return v;
}
#define CDR(v) ((cd_real)fz_fit((v), sizeof(cd_real)))
#define DMR(v) ((dem_real)fz_fit((v), sizeof(dem_real)))
#define LBR(v) ((lbm_real)fz_fit((v), sizeof(lbm_real)))

static int fz_finite(double v) { return v == v && v - v == 0; }

/* ---- trace and failure -------------------------------------------------------------- */

static int fz_tracing = -1;
static char fz_log[8192];
static size_t fz_log_len;

static void fz_note(const char *fmt, ...) {
    va_list ap;
    char line[256];
    int k;
    va_start(ap, fmt);
    k = vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (k < 0) return;
    if (fz_tracing) fprintf(stderr, "fuzz_api: %s\n", line);
    if (fz_log_len + strlen(line) + 2 >= sizeof fz_log) fz_log_len = 0; /* keep the last part */
    memcpy(fz_log + fz_log_len, line, strlen(line));
    fz_log_len += strlen(line);
    fz_log[fz_log_len++] = '\n';
    fz_log[fz_log_len] = '\0';
}

static void fz_fail(int line, const char *what) {
    fprintf(stderr, "fuzz_api.c:%d: invariant failed: %s\ncalls so far:\n%s", line, what, fz_log);
    abort();
}
#define FZ_ASSERT(c)                              \
    do {                                          \
        if (!(c)) fz_fail(__LINE__, #c);          \
    } while (0)

/* ---- snapshots: copy regions before a call, compare after ---------------------------- */

#define FZ_REGIONS 64
typedef struct fz_snap {
    int k;
    const void *p[FZ_REGIONS];
    size_t n[FZ_REGIONS];
    unsigned char *c[FZ_REGIONS];
    const char *name[FZ_REGIONS];
} fz_snap;

static void fz_keep(fz_snap *s, const char *name, const void *p, size_t n) {
    if (!p || n == 0 || s->k >= FZ_REGIONS) return;
    s->p[s->k] = p;
    s->n[s->k] = n;
    s->name[s->k] = name;
    s->c[s->k] = (unsigned char *)malloc(n);
    if (!s->c[s->k]) abort();
    memcpy(s->c[s->k], p, n);
    s->k++;
}
/* the first region that changed, or NULL */
static const char *fz_changed(const fz_snap *s) {
    int i;
    for (i = 0; i < s->k; ++i)
        if (memcmp(s->p[i], s->c[i], s->n[i]) != 0) return s->name[i];
    return NULL;
}
/* region p changed (0 when it is not kept) */
static int fz_region_changed(const fz_snap *s, const void *p) {
    int i;
    for (i = 0; i < s->k; ++i)
        if (s->p[i] == p) return memcmp(s->p[i], s->c[i], s->n[i]) != 0;
    return 0;
}
static void fz_drop(fz_snap *s) {
    int i;
    for (i = 0; i < s->k; ++i) free(s->c[i]);
    s->k = 0;
}
static void fz_same(fz_snap *s, int line, const char *call, int status) {
    const char *what = fz_changed(s);
    if (what) {
        char msg[200];
        snprintf(msg, sizeof msg, "%s returned %d but changed %s", call, status, what);
        fz_fail(line, msg);
    }
    fz_drop(s);
}
#define FZ_SAME(s, call, st) fz_same((s), __LINE__, (call), (st))

/* exact-length allocations (ASan sees one past); count 0 still gives a pointer */
/* The longest array a builder's output gets at its exact length (a caller's buffers:
   the builders are O(their length); longer ones are given short arrays, so that the
   refusal is what runs): within libFuzzer's default memory limit with the sanitizers. */
#define FZ_ARRAY_MAX (1 << 21)

static void *fz_alloc(size_t count, size_t size) {
    size_t bytes = count * size > 0 ? count * size : 1;
    void *p = malloc(bytes);
    if (!p) abort();
    memset(p, 0, bytes);
    return p;
}

/* A work block of `need` bytes, or a faulty one: short, missing, misaligned, empty.
   *raw is what to free. */
static void *fz_work(fz_in *in, size_t need, size_t *bytes, void **raw) {
    int v = fz_u8(in) < 216 ? 0 : 1 + fz_pick(in, 4);
    size_t off = 0, len = need;
    unsigned char *b;
    if (v == 1) len = need > 0 ? need - 1 - (size_t)fz_pick(in, need > 64 ? 64 : (int)need) : 0;
    if (v == 3) off = 1 + (size_t)fz_pick(in, 7);
    if (v == 4) len = 0;
    b = (unsigned char *)malloc(off + len + 1);
    if (!b) abort();
    memset(b, 0, off + len + 1);
    *raw = b;
    *bytes = len;
    if (v == 2) {
        *bytes = need;
        return NULL;
    }
    return b + off;
}

/* =====================================================================================
   0. coaldiff.h: diffusion
   ===================================================================================== */

#define CZ_N 12
#define CZ_L 24

typedef struct cdz {
    int n, nl;
    cd_real *c, *m, *kenv, *cenv, *ksurf, *g, *oi, *oj;
    unsigned char *role;
    int *li, *lj, *open;
    double *rel;
    void *raw;
    cd_system s;
    cd_exposure e;
    int measures_changed;       /* m[] since the last cd_prepare: the link rows keep 1/measure from it */
} cdz;

static void cdz_work(cdz *z, fz_in *in) {
    cd_method m = (cd_method)fz_pick(in, 4);
    size_t need = cd_work_bytes(&z->s, m);
    free(z->raw);
    z->s.work = fz_work(in, need, &z->s.work_bytes, &z->raw);
}

static void cdz_keep(fz_snap *sn, const cdz *z, int budgets) {
    size_t n = (size_t)z->n, nl = (size_t)z->nl;
    fz_keep(sn, "c", z->c, n * sizeof(cd_real));
    fz_keep(sn, "released_each", z->rel, n * sizeof(double));
    fz_keep(sn, "k_env", z->kenv, n * sizeof(cd_real));
    fz_keep(sn, "role", z->role, n);
    fz_keep(sn, "g", z->g, nl * sizeof(cd_real));
    fz_keep(sn, "k_surface", z->ksurf, n * sizeof(cd_real));
    fz_keep(sn, "c_env", z->cenv, n * sizeof(cd_real));
    fz_keep(sn, "measure", z->m, n * sizeof(cd_real));
    fz_keep(sn, "links i", z->li, nl * sizeof(int));
    fz_keep(sn, "links j", z->lj, nl * sizeof(int));
    if (budgets) {
        fz_keep(sn, "s.released", &z->s.released, sizeof(double));
        fz_keep(sn, "s.rounding", &z->s.rounding, sizeof(double));
        fz_keep(sn, "s.dt_max", &z->s.dt_max, sizeof(double));
    }
}

/* held + released - rounding and its scale, from the caller's view (0 when not
   representable) */
static int cdz_total(const cdz *z, double *total, double *scale) {
    cd_stats st;
    double sc = 0;
    int i;
    if (cd_get_stats(&z->s, &st) != CD_OK) return 0;
    for (i = 0; i < z->s.p.n; ++i) {
        double m = z->s.p.measure ? (double)z->s.p.measure[i] : (double)z->s.p.measure_all;
        sc += fabs(m * (double)z->s.p.c[i]);
    }
    sc += fabs(z->s.released) + fabs(z->s.rounding);
    *total = st.total;
    *scale = sc;
    return fz_finite(sc);
}

/* The most a step of length dt can move through the links and to the environment:
   dt (sum of conductances) times the spread of the concentrations (the steps keep
   them within their range and the environment's). Fixed particles count what they
   give and take, each link's flow once at each end, so a step between reservoirs
   moves amounts of this size whose sum is 0 only to their round-off. */
static double cdz_flow_scale(const cdz *z, double dt) {
    double lo = HUGE_VAL, hi = -HUGE_VAL, g = 0;
    int i, k;
    for (i = 0; i < z->s.p.n; ++i) {
        double c = (double)z->s.p.c[i];
        lo = c < lo ? c : lo; hi = c > hi ? c : hi;
        if (z->s.p.role && z->s.p.role[i] == CD_EXPOSED && z->s.p.k_env && z->s.p.c_env) {
            double ce = (double)z->s.p.c_env[i];
            lo = ce < lo ? ce : lo; hi = ce > hi ? ce : hi;
            g += fabs((double)z->s.p.k_env[i]);
        }
    }
    for (k = 0; k < z->s.l.n; ++k) g += fabs(z->s.l.g ? (double)z->s.l.g[k] : (double)z->s.l.g_all);
    return hi > lo ? 2 * fabs(dt) * g * (hi - lo) : 0;
}

static void cdz_after_ok_step(const cdz *z, const char *call, int had_total, double total0, double scale0) {
    int i;
    double total1, scale1;
    (void)call;
    for (i = 0; i < z->s.p.n; ++i) {
        FZ_ASSERT(fz_finite((double)z->c[i]));
        if (z->s.p.released_each) FZ_ASSERT(fz_finite(z->rel[i]));
    }
    FZ_ASSERT(fz_finite(z->s.released));
    FZ_ASSERT(fz_finite(z->s.rounding));
    if (had_total && cdz_total(z, &total1, &scale1)) {
        /* the budget to round-off of the largest amount involved (held, released,
           or moved in the step: cdz_flow_scale); float builds keep the amounts in
           float (rounding tracks what c cannot take up) */
        double eps = sizeof(cd_real) < sizeof(double) ? 1e-5 : 1e-11;
        double sc = scale0 > scale1 ? scale0 : scale1;
        if (!(fabs(total1 - total0) <= eps * sc + 1e-300)) {
            fz_note("budget: total %.17g -> %.17g, scale %.3g", total0, total1, sc);
            FZ_ASSERT(fabs(total1 - total0) <= eps * sc + 1e-300);
        }
    }
}

static int cdz_state_finite(const cdz *z) {
    int i;
    for (i = 0; i < z->s.p.n; ++i)
        if (!fz_finite((double)z->c[i]) || (z->s.p.released_each && !fz_finite(z->rel[i]))) return 0;
    return fz_finite(z->s.released) && fz_finite(z->s.rounding);
}

static double cdz_dt(fz_in *in, double dt_max) {
    static const double f[] = {0, 0.25, 0.5, 1, 1.0000001, 2, 10, 100, 1e4, 1e9, -1, 0.999};
    unsigned b = fz_u8(in);
    if (b < 200) return f[b % (sizeof f / sizeof f[0])] * dt_max;
    return fz_num(in, 0, 1);
}

static void cdz_run(fz_in *in) {
    cdz z;
    int i, k, ops, flags;
    memset(&z, 0, sizeof z);
    z.n = fz_int(in, 0, CZ_N);
    z.nl = fz_int(in, 0, CZ_L);
    z.c = (cd_real *)fz_alloc((size_t)z.n, sizeof(cd_real));
    z.m = (cd_real *)fz_alloc((size_t)z.n, sizeof(cd_real));
    z.kenv = (cd_real *)fz_alloc((size_t)z.n, sizeof(cd_real));
    z.cenv = (cd_real *)fz_alloc((size_t)z.n, sizeof(cd_real));
    z.ksurf = (cd_real *)fz_alloc((size_t)z.n, sizeof(cd_real));
    z.role = (unsigned char *)fz_alloc((size_t)z.n, 1);
    z.rel = (double *)fz_alloc((size_t)z.n, sizeof(double));
    z.g = (cd_real *)fz_alloc((size_t)z.nl, sizeof(cd_real));
    z.oi = (cd_real *)fz_alloc((size_t)z.nl, sizeof(cd_real));
    z.oj = (cd_real *)fz_alloc((size_t)z.nl, sizeof(cd_real));
    z.li = (int *)fz_alloc((size_t)z.nl, sizeof(int));
    z.lj = (int *)fz_alloc((size_t)z.nl, sizeof(int));
    z.open = (int *)fz_alloc(8, sizeof(int));
    for (i = 0; i < z.n; ++i) {
        unsigned b;
        z.c[i] = CDR(fz_num(in, 0, 2));
        z.m[i] = CDR(fz_num(in, 0.1, 4));
        b = fz_u8(in);
        z.role[i] = (unsigned char)(b < 220 ? b % 3 : b);
        z.kenv[i] = CDR(fz_num(in, 0, 2));
        z.cenv[i] = CDR(fz_num(in, 0, 1));
    }
    {
        int chain = fz_chance(in, 160);
        for (k = 0; k < z.nl; ++k) {
            if (chain && z.n > 0) { /* neighbours, then second neighbours, ... (a pair may repeat) */
                z.li[k] = k % z.n;
                z.lj[k] = (k % z.n + 1 + k / z.n) % z.n;
                if (fz_chance(in, 16)) z.li[k] = fz_index(in, z.n);
            } else {
                z.li[k] = fz_index(in, z.n);
                z.lj[k] = fz_index(in, z.n);
            }
            z.g[k] = CDR(fz_num(in, 0, 3));
            z.oi[k] = CDR(fz_num(in, 0, 2));
            z.oj[k] = CDR(fz_num(in, 0, 2));
        }
    }
    flags = (int)fz_u8(in);
    z.s = cd_default_system();
    z.s.p.n = z.n;
    z.s.p.c = z.c;
    z.s.p.measure = flags & 1 ? NULL : z.m;
    if (flags & 1) z.s.p.measure_all = CDR(fz_num(in, 0.1, 4));
    z.s.p.role = flags & 2 ? NULL : z.role;
    z.s.p.k_env = flags & 4 ? NULL : z.kenv;
    z.s.p.c_env = flags & 8 ? NULL : z.cenv;
    z.s.p.released_each = flags & 16 ? NULL : z.rel;
    z.s.l.n = z.nl;
    z.s.l.i = z.li;
    z.s.l.j = z.lj;
    z.s.l.g = flags & 32 ? NULL : z.g;
    if (flags & 32) z.s.l.g_all = CDR(fz_num(in, 0, 3));
    z.s.max_substeps = 20000; /* the fuzzer's own bound on one call's work */
    if (flags & 64) {
        static const int subs[] = {1, 10, 1000, 20000, 0, -1};
        z.s.cg_tol = fz_num(in, 1e-14, 1e-6);
        z.s.cg_max_iter = fz_int(in, -1, 3000);
        z.s.max_substeps = subs[fz_pick(in, 6)];
    }
    z.e = cd_default_exposure();
    z.e.k_surface = fz_chance(in, 32) ? NULL : z.ksurf;
    z.e.open_i = fz_chance(in, 128) ? NULL : z.oi;
    z.e.open_j = fz_chance(in, 128) ? NULL : z.oj;
    z.e.open_all = CDR(fz_num(in, 0, 2));
    z.e.k_env = z.kenv;
    z.e.role = z.role;
    z.e.g = z.g;
    cdz_work(&z, in);
    fz_note("cd: n %d, links %d, flags %d", z.n, z.nl, flags);

    for (ops = 0; ops < 32 && fz_more(in); ++ops) {
        fz_snap sn;
        int op = fz_pick(in, 13), st;
        long where = -7;
        memset(&sn, 0, sizeof sn);
        switch (op) {
        case 0: /* cd_check writes nothing of the caller's */
            cdz_keep(&sn, &z, 1);
            st = cd_check(&z.s, &where);
            fz_note("cd_check -> %d at %ld", st, where);
            FZ_ASSERT(st == CD_OK ? where == -1 : (where >= -1 && where < (z.n > z.nl ? z.n : z.nl)));
            FZ_SAME(&sn, "cd_check", st);
            break;
        case 1: { /* cd_prepare: a limit > 0, or nothing changed */
            cdz_keep(&sn, &z, 1);
            st = cd_prepare(&z.s);
            fz_note("cd_prepare -> %d, dt_max %.17g", st, z.s.dt_max);
            if (st == CD_OK) {
                FZ_ASSERT(z.s.dt_max > 0); /* and not NaN */
                z.measures_changed = 0;
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "cd_prepare", st);
            break;
        }
        case 2: { /* cd_stable_dt */
            double dt = -5;
            cdz_keep(&sn, &z, 1);
            st = cd_stable_dt(&z.s, &dt);
            fz_note("cd_stable_dt -> %d, %.17g", st, dt);
            FZ_ASSERT(st == CD_OK ? dt > 0 : dt == -5);
            FZ_SAME(&sn, "cd_stable_dt", st);
            break;
        }
        case 3:
        case 4: { /* cd_step / cd_advance with a method (4: an unknown one) */
            int adv = op == 4, mi = fz_pick(in, 5);
            cd_method m = mi < 4 ? (cd_method)mi : (cd_method)(fz_chance(in, 128) ? 4 : -1);
            double dt = cdz_dt(in, z.s.dt_max), total0 = 0, scale0 = 0, dtm = z.s.dt_max;
            /* the budget holds for the measures cd_prepare saw (the header's
               THE LINK KERNEL: measures changed since need cd_prepare) */
            int had = !z.measures_changed && cdz_total(&z, &total0, &scale0), finite0 = cdz_state_finite(&z);
            if (had) scale0 += cdz_flow_scale(&z, dt);
            cdz_keep(&sn, &z, 1);
            z.s.last_iterations = -1;
            st = adv ? cd_advance(&z.s, m, dt) : cd_step(&z.s, m, dt);
            fz_note("%s(method %d, dt %.17g) -> %d, iterations %d", adv ? "cd_advance" : "cd_step", (int)m, dt, st,
                    z.s.last_iterations);
            if (st == CD_OK) {
                /* a step of length 0 too: every method refuses a non-finite state */
                FZ_ASSERT(finite0);
                FZ_ASSERT(memcmp(&dtm, &z.s.dt_max, sizeof dtm) == 0);
                cdz_after_ok_step(&z, "step", had, total0, scale0);
                fz_drop(&sn);
            } else if (adv && m == CD_EULER && z.s.last_iterations > 0) {
                /* documented: the state after the sub-steps before the failing one */
                cdz_after_ok_step(&z, "advance", 0, 0, 0);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, adv ? "cd_advance" : "cd_step", st);
            break;
        }
        case 5: { /* cd_get_stats */
            cd_stats out;
            memset(&out, 0x5a, sizeof out);
            cdz_keep(&sn, &z, 1);
            st = cd_get_stats(&z.s, &out);
            fz_note("cd_get_stats -> %d", st);
            if (st == CD_OK) {
                FZ_ASSERT(fz_finite(out.held) && fz_finite(out.released) && fz_finite(out.rounding) &&
                          fz_finite(out.total));
            } else {
                unsigned char junk[sizeof out];
                memset(junk, 0x5a, sizeof junk);
                FZ_ASSERT(memcmp(junk, &out, sizeof out) == 0);
            }
            FZ_SAME(&sn, "cd_get_stats", st);
            break;
        }
        case 6: { /* the host changes something */
            int what = fz_pick(in, 16), i2 = z.n > 0 ? fz_pick(in, z.n) : 0, k2 = z.nl > 0 ? fz_pick(in, z.nl) : 0;
            double v = fz_num(in, 0, 2);
            fz_note("cd host change %d at %d/%d: %.17g", what, i2, k2, v);
            switch (what) {
            case 0: if (z.n) z.c[i2] = CDR(v); break;
            case 1: if (z.n) { z.m[i2] = CDR(v); z.measures_changed = 1; } break;
            case 2: if (z.n) z.role[i2] = (unsigned char)fz_u8(in); break;
            case 3: if (z.n) z.kenv[i2] = CDR(v); break;
            case 4: if (z.n) z.cenv[i2] = CDR(v); break;
            case 5: if (z.nl) z.g[k2] = CDR(v); break;
            case 6: if (z.nl) z.li[k2] = fz_index(in, z.n); break;
            case 7: if (z.nl) z.lj[k2] = fz_index(in, z.n); break;
            case 8: z.s.p.measure_all = CDR(v); break;
            case 9: z.s.l.g_all = CDR(v); break;
            case 10: z.s.cg_tol = v; break;
            case 11: z.s.cg_max_iter = fz_int(in, -2, 3000); break;
            case 12: z.s.dt_max = fz_chance(in, 128) ? v : v * z.s.dt_max; break;
            case 13: z.s.p.n = fz_int(in, 0, z.n); break;
            case 14: z.s.l.n = fz_int(in, 0, z.nl); break;
            default: /* views on or off */
                switch (fz_pick(in, 5)) {
                case 0: z.s.p.measure = z.s.p.measure ? NULL : z.m; break;
                case 1: z.s.p.role = z.s.p.role ? NULL : z.role; break;
                case 2: z.s.p.k_env = z.s.p.k_env ? NULL : z.kenv; break;
                case 3: z.s.p.c_env = z.s.p.c_env ? NULL : z.cenv; break;
                default: z.s.l.g = z.s.l.g ? NULL : z.g; break;
                }
            }
            break;
        }
        case 7: { /* the surface rule, then the exposure */
            int zc = fz_int(in, -1, 8);
            double gv = fz_num(in, 0, 3);
            fz_keep(&sn, "k_surface", z.ksurf, (size_t)z.n * sizeof(cd_real));
            cdz_keep(&sn, &z, 1);
            st = cd_surface_from_coordination(&z.s, zc, gv, z.ksurf);
            fz_note("cd_surface_from_coordination(z %d, g %.17g) -> %d", zc, gv, st);
            if (st != CD_OK) {
                FZ_SAME(&sn, "cd_surface_from_coordination", st);
                break;
            }
            for (i = 0; i < z.s.p.n; ++i) FZ_ASSERT(fz_finite((double)z.ksurf[i]) && z.ksurf[i] >= 0);
            fz_drop(&sn);
            /* fall through to the exposure */
        }
        /* fall through */
        case 8: {
            cdz_keep(&sn, &z, 1);
            st = cd_expose_surface(&z.s, &z.e);
            fz_note("cd_expose_surface -> %d", st);
            if (st == CD_OK) {
                FZ_ASSERT(z.s.dt_max == 0);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "cd_expose_surface", st);
            break;
        }
        case 9: { /* open broken links */
            int count = fz_int(in, 0, 8), opened = -3;
            for (k = 0; k < count; ++k) z.open[k] = fz_index(in, z.nl);
            cdz_keep(&sn, &z, 1);
            st = cd_open_links(&z.s, &z.e, fz_chance(in, 8) ? NULL : z.open, count, &opened);
            fz_note("cd_open_links(count %d) -> %d, opened %d, dt_max %.17g", count, st, opened, z.s.dt_max);
            if (st == CD_OK) {
                FZ_ASSERT(opened >= 0 && opened <= count);
                FZ_ASSERT(opened == 0 || z.s.dt_max > 0);
                fz_drop(&sn);
            } else {
                FZ_ASSERT(opened == -3);
                FZ_SAME(&sn, "cd_open_links", st);
            }
            break;
        }
        case 10: /* a new work block */
            cdz_work(&z, in);
            fz_note("cd work %zu bytes at %p", z.s.work_bytes, z.s.work);
            break;
        case 11: { /* the exposure's views: the host may point them elsewhere */
            int what = fz_pick(in, 4);
            fz_note("cd exposure change %d", what);
            if (what == 0) z.e.k_env = z.e.k_env ? NULL : z.kenv;
            if (what == 1) z.e.g = z.e.g ? NULL : z.g;
            if (what == 2) z.e.open_all = CDR(fz_num(in, 0, 2));
            if (what == 3 && z.nl) z.oi[fz_pick(in, z.nl)] = CDR(fz_num(in, 0, 2));
            break;
        }
        default: { /* rkl2 stage count */
            double dt = fz_num(in, 0, 100), dtm = fz_num(in, 0, 1);
            int stg = cd_rkl2_stages(dt, dtm);
            fz_note("cd_rkl2_stages(%.17g, %.17g) -> %d", dt, dtm, stg);
            break;
        }
        }
    }
    free(z.c); free(z.m); free(z.kenv); free(z.cenv); free(z.ksurf); free(z.role); free(z.rel);
    free(z.g); free(z.oi); free(z.oj); free(z.li); free(z.lj); free(z.open); free(z.raw);
}

/* =====================================================================================
   1. dem.h: mechanics
   ===================================================================================== */

#define DZ_N 9
#define DZ_B 24

typedef struct demz {
    int n, nb, nw, cap, bcap;
    dem_real *x, *y, *vx, *vy, *th, *om, *fx, *fy, *tq, *rad, *mass, *inert, *fxe, *fye, *tqe;
    unsigned char *flag;
    int *bi, *bj, *blist;
    dem_real *rest, *ai, *aj, *strength;
    unsigned char *broken;
    dem_real *px, *py, *nx, *ny, *wvx, *wvy, *wmass, *wfex, *wfey, *wfx, *wfy;
    unsigned char *wmode;
    int *ci, *cj, *cb;
    dem_real *cut;
    void *raw;
    dem_system s;
} demz;

static void demz_work(demz *z, fz_in *in) {
    size_t need = dem_work_bytes(&z->s);
    free(z->raw);
    z->s.work = fz_work(in, need, &z->s.work_bytes, &z->raw);
}

/* the caller's arrays and the counters a failed call must leave alone */
static void demz_keep(fz_snap *sn, const demz *z) {
    size_t n = (size_t)z->n * sizeof(dem_real), nb = (size_t)z->nb, nw = (size_t)z->nw * sizeof(dem_real);
    size_t cap = (size_t)z->cap;
    fz_keep(sn, "x", z->x, n); fz_keep(sn, "y", z->y, n);
    fz_keep(sn, "vx", z->vx, n); fz_keep(sn, "vy", z->vy, n);
    fz_keep(sn, "theta", z->th, n); fz_keep(sn, "omega", z->om, n);
    fz_keep(sn, "fx", z->fx, n); fz_keep(sn, "fy", z->fy, n); fz_keep(sn, "torque", z->tq, n);
    fz_keep(sn, "radius", z->rad, n); fz_keep(sn, "mass", z->mass, n); fz_keep(sn, "inertia", z->inert, n);
    fz_keep(sn, "bond i", z->bi, nb * sizeof(int)); fz_keep(sn, "bond j", z->bj, nb * sizeof(int));
    fz_keep(sn, "rest", z->rest, nb * sizeof(dem_real));
    fz_keep(sn, "ai", z->ai, nb * sizeof(dem_real)); fz_keep(sn, "aj", z->aj, nb * sizeof(dem_real));
    fz_keep(sn, "broken", z->broken, nb);
    fz_keep(sn, "wall px", z->px, nw); fz_keep(sn, "wall py", z->py, nw);
    fz_keep(sn, "wall vx", z->wvx, nw); fz_keep(sn, "wall vy", z->wvy, nw);
    fz_keep(sn, "wall fx", z->wfx, nw); fz_keep(sn, "wall fy", z->wfy, nw);
    fz_keep(sn, "contact i", z->ci, cap * sizeof(int)); fz_keep(sn, "contact j", z->cj, cap * sizeof(int));
    fz_keep(sn, "contact bond", z->cb, cap * sizeof(int)); fz_keep(sn, "contact ut", z->cut, cap * sizeof(dem_real));
    fz_keep(sn, "c.n", &z->s.c.n, sizeof z->s.c.n);
    fz_keep(sn, "t", &z->s.t, sizeof z->s.t);
    fz_keep(sn, "n_broken_total", &z->s.n_broken_total, sizeof z->s.n_broken_total);
    fz_keep(sn, "rebuilds", &z->s.rebuilds, sizeof z->s.rebuilds);
}

static void demz_finite(const demz *z) {
    int i, k;
    for (i = 0; i < z->s.p.n; ++i) {
        FZ_ASSERT(fz_finite((double)z->x[i]) && fz_finite((double)z->y[i]));
        FZ_ASSERT(fz_finite((double)z->vx[i]) && fz_finite((double)z->vy[i]));
        FZ_ASSERT(fz_finite((double)z->th[i]) && fz_finite((double)z->om[i]));
        FZ_ASSERT(fz_finite((double)z->fx[i]) && fz_finite((double)z->fy[i]) && fz_finite((double)z->tq[i]));
    }
    for (k = 0; k < z->s.w.n; ++k) {
        FZ_ASSERT(fz_finite((double)z->px[k]) && fz_finite((double)z->py[k]));
        FZ_ASSERT(fz_finite((double)z->wvx[k]) && fz_finite((double)z->wvy[k]));
        FZ_ASSERT(fz_finite((double)z->wfx[k]) && fz_finite((double)z->wfy[k]));
    }
    FZ_ASSERT(z->s.c.n >= 0 && z->s.c.n <= z->s.c.cap);
    for (k = 0; k < z->s.c.n; ++k) FZ_ASSERT(fz_finite((double)z->cut[k]));
}

static double demz_dt(fz_in *in, const demz *z) {
    static const double f[] = {0.1, 0.15, 0.2, 0.5, 1, 1.001, 2, 10, 0};
    double dc = 0;
    unsigned b = fz_u8(in);
    if (b < 224 && dem_critical_dt(&z->s, &dc) == DEM_OK && fz_finite(dc))
        return f[b % (sizeof f / sizeof f[0])] * dc;
    return fz_num(in, 1e-4, 0.1);
}

/* one dem_step, checked: OK -> finite; a failure before moving -> nothing changed;
   after moving (documented) -> t advanced by dt */
static int demz_step(demz *z, double dt) {
    fz_snap sn;
    double t0 = z->s.t, t1 = t0 + dt;
    unsigned char *was = (unsigned char *)fz_alloc((size_t)z->nb, 1);
    int st, k, taken;
    const char *what;
    memset(&sn, 0, sizeof sn);
    memcpy(was, z->broken, (size_t)z->nb);
    demz_keep(&sn, z);
    st = dem_step(&z->s, dt);
    what = fz_changed(&sn);
    taken = z->s.t != t0 || (what && (st == DEM_ERR_NON_FINITE || st == DEM_ERR_BLOW_UP || st == DEM_ERR_CAPACITY ||
                                      st == DEM_ERR_BAD_BOND || st == DEM_ERR_NOT_PREPARED));
    if (st != DEM_OK || fz_tracing) fz_note("dem_step(%.17g) -> %d%s", dt, st, taken ? " (taken)" : "");
    if (st == DEM_OK || taken) {
        FZ_ASSERT(memcmp(&z->s.t, &t1, sizeof t1) == 0);
        for (k = 0; k < z->nb; ++k) FZ_ASSERT(z->broken[k] >= was[k]); /* never set back */
        if (st == DEM_OK) demz_finite(z);
        if (st == DEM_ERR_CAPACITY) FZ_ASSERT(z->s.n_broken > z->s.broken_cap);
        if (st != DEM_OK)
            FZ_ASSERT(st == DEM_ERR_NON_FINITE || st == DEM_ERR_BLOW_UP || st == DEM_ERR_CAPACITY ||
                      st == DEM_ERR_BAD_BOND || st == DEM_ERR_NOT_PREPARED);
        fz_drop(&sn);
    } else
        FZ_SAME(&sn, "dem_step", st);
    free(was);
    return st;
}

/* a packing builder's OK result: the counts fit the capacities, positions finite, every
   link joins two different disks of the packing */
static void fz_built_ok(const dem_real *x, const dem_real *y, int np, int capn, const int *li, const int *lj, int nl,
                        int capl) {
    int k;
    FZ_ASSERT(np <= capn && nl <= capl);
    for (k = 0; k < np; ++k) FZ_ASSERT(fz_finite((double)x[k]) && fz_finite((double)y[k]));
    for (k = 0; k < nl; ++k) FZ_ASSERT(li[k] >= 0 && li[k] < np && lj[k] >= 0 && lj[k] < np && li[k] != lj[k]);
}

static void demz_builders(fz_in *in) {
    /* dem_random_pack runs thousands of steps (a second at -O2, a minute under the
       sanitizers): only with FUZZ_API_PACK set; tests/test_dem_mechanics.c packs
       the small and stiff cases */
    static int pack = -1;
    int which, st, np = -9, nl = -9, k;
    if (pack < 0) pack = getenv("FUZZ_API_PACK") != NULL;
    which = pack ? fz_pick(in, 3) : fz_pick(in, 2);
    fz_snap sn;
    memset(&sn, 0, sizeof sn);
    if (which == 0) {
        static const int big[] = {0, -1, 1, 2, 3, 46341, 65536, INT_MAX};
        dem_hex h = dem_default_hex();
        h.rows = fz_chance(in, 200) ? fz_int(in, -1, 12) : big[fz_pick(in, 8)];
        h.cols = fz_chance(in, 200) ? fz_int(in, -1, 12) : big[fz_pick(in, 8)];
        h.radius = DMR(fz_num(in, 0.5, 2));
        h.periodic_x = fz_chance(in, 240) ? fz_pick(in, 2) : fz_int(in, -3, 3);
        st = dem_hex_counts(&h, &np, &nl);
        fz_note("dem_hex_counts(%d x %d, r %.17g, periodic %d) -> %d: %d, %d", h.rows, h.cols, (double)h.radius,
                h.periodic_x, st, np, nl);
        if (st == DEM_OK) FZ_ASSERT(np >= 0 && nl >= 0);
        {
            int capn = st == DEM_OK && np <= FZ_ARRAY_MAX && fz_chance(in, 200) ? np : fz_int(in, 0, 16);
            int capl = st == DEM_OK && nl <= FZ_ARRAY_MAX && fz_chance(in, 200) ? nl : fz_int(in, 0, 40);
            dem_real *x = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
            dem_real *y = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
            int *row = (int *)fz_alloc((size_t)capn, sizeof(int));
            int *li = (int *)fz_alloc((size_t)capl, sizeof(int)), *lj = (int *)fz_alloc((size_t)capl, sizeof(int));
            fz_keep(&sn, "x", x, (size_t)capn * sizeof(dem_real)); fz_keep(&sn, "y", y, (size_t)capn * sizeof(dem_real));
            fz_keep(&sn, "row", row, (size_t)capn * sizeof(int));
            fz_keep(&sn, "li", li, (size_t)capl * sizeof(int)); fz_keep(&sn, "lj", lj, (size_t)capl * sizeof(int));
            st = dem_hex_build(&h, x, y, fz_chance(in, 64) ? NULL : row, capn, li, lj, capl);
            fz_note("dem_hex_build(cap %d, %d) -> %d", capn, capl, st);
            if (st == DEM_OK) {
                fz_built_ok(x, y, np, capn, li, lj, nl, capl);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "dem_hex_build", st);
            free(x); free(y); free(row); free(li); free(lj);
        }
    } else if (which == 1) {
        dem_disc d = dem_default_disc();
        d.radius = fz_num(in, 0, 6);
        d.disk_radius = DMR(fz_num(in, 0.5, 2));
        st = dem_disc_counts(&d, &np, &nl);
        fz_note("dem_disc_counts(R %.17g, r %.17g) -> %d: %d, %d", d.radius, (double)d.disk_radius, st, np, nl);
        if (st == DEM_OK) FZ_ASSERT(np >= 0 && nl >= 0);
        {
            int capn = st == DEM_OK && np <= FZ_ARRAY_MAX && fz_chance(in, 200) ? np : fz_int(in, 0, 16);
            int capl = st == DEM_OK && nl <= FZ_ARRAY_MAX && fz_chance(in, 200) ? nl : fz_int(in, 0, 40);
            dem_real *x = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
            dem_real *y = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
            unsigned char *lost = (unsigned char *)fz_alloc((size_t)capn, 1);
            int *li = (int *)fz_alloc((size_t)capl, sizeof(int)), *lj = (int *)fz_alloc((size_t)capl, sizeof(int));
            fz_keep(&sn, "x", x, (size_t)capn * sizeof(dem_real)); fz_keep(&sn, "y", y, (size_t)capn * sizeof(dem_real));
            fz_keep(&sn, "lost", lost, (size_t)capn);
            fz_keep(&sn, "li", li, (size_t)capl * sizeof(int)); fz_keep(&sn, "lj", lj, (size_t)capl * sizeof(int));
            st = dem_disc_build(&d, x, y, fz_chance(in, 64) ? NULL : lost, capn, li, lj, capl);
            fz_note("dem_disc_build(cap %d, %d) -> %d", capn, capl, st);
            if (st == DEM_OK) {
                fz_built_ok(x, y, np, capn, li, lj, nl, capl);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "dem_disc_build", st);
            free(x); free(y); free(lost); free(li); free(lj);
        }
    } else {
        dem_pack_spec sp = dem_default_pack_spec();
        size_t bytes;
        void *raw, *w;
        double box[4] = {-1, -1, -1, -1};
        int n;
        /* a pack takes seconds under the sanitizers: few and small here */
        static const int ns[] = {-1, 0, 1, 2, 3};
        sp.n = ns[fz_pick(in, 5)];
        sp.r_min = fz_num(in, 0.1, 1);
        sp.r_max = fz_chance(in, 200) ? sp.r_min * fz_num(in, 1, 2) : fz_num(in, 0, 2);
        sp.aspect = fz_num(in, 0.3, 3);
        sp.seed = fz_u16(in);
        n = sp.n > 0 ? sp.n : 0;
        w = fz_work(in, dem_pack_work_bytes(sp.n), &bytes, &raw);
        {
            dem_real *x = (dem_real *)fz_alloc((size_t)n, sizeof(dem_real));
            dem_real *y = (dem_real *)fz_alloc((size_t)n, sizeof(dem_real));
            dem_real *r = (dem_real *)fz_alloc((size_t)n, sizeof(dem_real));
            st = dem_random_pack(&sp, x, y, r, w, bytes, box);
            fz_note("dem_random_pack(n %d, r %.17g..%.17g, aspect %.17g) -> %d", sp.n, sp.r_min, sp.r_max, sp.aspect, st);
            if (st == DEM_OK) {
                for (k = 0; k < n; ++k)
                    FZ_ASSERT(fz_finite((double)x[k]) && fz_finite((double)y[k]) && fz_finite((double)r[k]) && r[k] > 0);
                for (k = 0; k < 4; ++k) FZ_ASSERT(fz_finite(box[k]));
            }
            FZ_ASSERT(st != DEM_ERR_NON_FINITE); /* "never expected" (BLOW_UP is, for a wide radius range) */
            free(x); free(y); free(r);
        }
        free(raw);
    }
}

static void demz_run(fz_in *in) {
    demz z;
    int i, k, ops, flags, per_row;
    double r0, speed;
    memset(&z, 0, sizeof z);
    if (fz_chance(in, 24)) {
        demz_builders(in);
        return;
    }
    z.n = fz_int(in, 0, DZ_N);
    z.nw = fz_int(in, 0, 3);
#define DZ_ALLOC(p, cnt, T) (p) = (T *)fz_alloc((size_t)(cnt), sizeof(T))
    DZ_ALLOC(z.x, z.n, dem_real); DZ_ALLOC(z.y, z.n, dem_real); DZ_ALLOC(z.vx, z.n, dem_real);
    DZ_ALLOC(z.vy, z.n, dem_real); DZ_ALLOC(z.th, z.n, dem_real); DZ_ALLOC(z.om, z.n, dem_real);
    DZ_ALLOC(z.fx, z.n, dem_real); DZ_ALLOC(z.fy, z.n, dem_real); DZ_ALLOC(z.tq, z.n, dem_real);
    DZ_ALLOC(z.rad, z.n, dem_real); DZ_ALLOC(z.mass, z.n, dem_real); DZ_ALLOC(z.inert, z.n, dem_real);
    DZ_ALLOC(z.fxe, z.n, dem_real); DZ_ALLOC(z.fye, z.n, dem_real); DZ_ALLOC(z.tqe, z.n, dem_real);
    DZ_ALLOC(z.flag, z.n, unsigned char);
    r0 = fz_num(in, 0.5, 1.5);
    per_row = fz_int(in, 1, 4);
    for (i = 0; i < z.n; ++i) {
        int row = i / per_row, col = i % per_row;
        double gap = fz_chance(in, 200) ? 0 : fz_num(in, -0.2, 0.2);
        z.x[i] = DMR(r0 * (1 + 2 * col + (row % 2)) + gap * r0);
        z.y[i] = DMR(r0 * (1 + 1.7320508075688772 * row));
        if (fz_chance(in, 12)) z.x[i] = DMR(fz_num(in, 0, 10));
        if (fz_chance(in, 12)) z.y[i] = DMR(fz_num(in, 0, 10));
        z.rad[i] = DMR(fz_chance(in, 240) ? r0 : fz_num(in, 0.1, 2));
        z.mass[i] = DMR(fz_chance(in, 240) ? 3.14159265358979 * r0 * r0 : fz_num(in, 0.1, 5));
        z.inert[i] = DMR(fz_chance(in, 240) ? 0.5 * (double)z.mass[i] * (double)z.rad[i] * (double)z.rad[i]
                                            : fz_num(in, 0.1, 5));
        if (fz_chance(in, 40)) { z.vx[i] = DMR(fz_num(in, -1, 1)); z.vy[i] = DMR(fz_num(in, -1, 1)); }
        if (fz_chance(in, 24)) z.om[i] = DMR(fz_num(in, -1, 1));
        if (fz_chance(in, 16)) z.th[i] = DMR(fz_num(in, -4, 4));
        z.flag[i] = (unsigned char)(fz_chance(in, 230) ? 0 : fz_chance(in, 200) ? 1 : fz_u8(in));
        z.fxe[i] = DMR(fz_num(in, -0.1, 0.1)); z.fye[i] = DMR(fz_num(in, -0.1, 0.1)); z.tqe[i] = DMR(fz_num(in, -0.1, 0.1));
    }
    /* bonds: every touching pair, or indices from the input */
    z.bi = (int *)fz_alloc(DZ_B, sizeof(int));
    z.bj = (int *)fz_alloc(DZ_B, sizeof(int));
    if (fz_chance(in, 180)) {
        for (i = 0; i < z.n && z.nb < DZ_B; ++i)
            for (k = i + 1; k < z.n && z.nb < DZ_B; ++k) {
                double dx = (double)z.x[k] - (double)z.x[i], dy = (double)z.y[k] - (double)z.y[i];
                if (dx * dx + dy * dy < 4.4 * r0 * r0) { z.bi[z.nb] = i; z.bj[z.nb] = k; z.nb++; }
            }
    } else {
        z.nb = fz_int(in, 0, 12);
        for (k = 0; k < z.nb; ++k) { z.bi[k] = fz_index(in, z.n); z.bj[k] = fz_index(in, z.n); }
    }
    DZ_ALLOC(z.rest, z.nb, dem_real); DZ_ALLOC(z.ai, z.nb, dem_real); DZ_ALLOC(z.aj, z.nb, dem_real);
    DZ_ALLOC(z.strength, z.nb, dem_real); DZ_ALLOC(z.broken, z.nb, unsigned char);
    for (k = 0; k < z.nb; ++k) z.strength[k] = DMR(fz_chance(in, 240) ? fz_num(in, 0.7, 1.3) : fz_num(in, -1, 1));
    /* walls: a floor, a roof and a side; moving towards the disks at `speed` */
    DZ_ALLOC(z.px, z.nw, dem_real); DZ_ALLOC(z.py, z.nw, dem_real); DZ_ALLOC(z.nx, z.nw, dem_real);
    DZ_ALLOC(z.ny, z.nw, dem_real); DZ_ALLOC(z.wvx, z.nw, dem_real); DZ_ALLOC(z.wvy, z.nw, dem_real);
    DZ_ALLOC(z.wmass, z.nw, dem_real); DZ_ALLOC(z.wfex, z.nw, dem_real); DZ_ALLOC(z.wfey, z.nw, dem_real);
    DZ_ALLOC(z.wfx, z.nw, dem_real); DZ_ALLOC(z.wfy, z.nw, dem_real); DZ_ALLOC(z.wmode, z.nw, unsigned char);
    speed = fz_num(in, 0, 0.5);
    for (k = 0; k < z.nw; ++k) {
        double top = 0;
        for (i = 0; i < z.n; ++i) if ((double)z.y[i] + (double)z.rad[i] > top) top = (double)z.y[i] + (double)z.rad[i];
        if (k == 0) { z.ny[k] = 1; z.wvy[k] = DMR(speed); }
        if (k == 1) { z.ny[k] = -1; z.py[k] = DMR(top); z.wvy[k] = DMR(-speed); }
        if (k == 2) { z.nx[k] = 1; }
        if (fz_chance(in, 12)) { z.nx[k] = DMR(fz_num(in, -1, 1)); z.ny[k] = DMR(fz_num(in, -1, 1)); }
        z.wmode[k] = (unsigned char)(fz_chance(in, 220) ? 0 : fz_chance(in, 200) ? 1 : fz_u8(in));
        z.wmass[k] = DMR(fz_num(in, 0.5, 10));
        z.wfex[k] = DMR(fz_num(in, -1, 1)); z.wfey[k] = DMR(fz_num(in, -1, 1));
    }
    {
        static const int caps[] = {0, 1, 3, -1, -2};
        int c = fz_pick(in, 8);
        z.cap = c < 5 ? caps[c] : 4 * z.n + 16;
        if (z.cap == -1) z.cap = 8 * z.n + 64;
        if (z.cap == -2) z.cap = z.n + 1;
        c = fz_pick(in, 4);
        z.bcap = c == 0 ? 0 : c == 1 ? 1 : z.nb;
    }
    DZ_ALLOC(z.ci, z.cap, int); DZ_ALLOC(z.cj, z.cap, int); DZ_ALLOC(z.cb, z.cap, int); DZ_ALLOC(z.cut, z.cap, dem_real);
    DZ_ALLOC(z.blist, z.bcap, int);
#undef DZ_ALLOC
    flags = (int)fz_u8(in);
    z.s = dem_default_system();
    z.s.p.n = z.n; z.s.p.x = z.x; z.s.p.y = z.y; z.s.p.vx = z.vx; z.s.p.vy = z.vy;
    z.s.p.theta = z.th; z.s.p.omega = z.om; z.s.p.fx = z.fx; z.s.p.fy = z.fy; z.s.p.torque = z.tq;
    z.s.p.radius = z.rad; z.s.p.mass = z.mass; z.s.p.inertia = z.inert;
    z.s.p.flag = flags & 1 ? z.flag : NULL;
    if (flags & 2) { z.s.p.fx_ext = z.fxe; z.s.p.fy_ext = z.fye; z.s.p.torque_ext = z.tqe; }
    z.s.b.n = z.nb; z.s.b.i = z.bi; z.s.b.j = z.bj; z.s.b.rest = z.rest; z.s.b.ai = z.ai; z.s.b.aj = z.aj;
    z.s.b.broken = z.broken; z.s.b.strength = flags & 4 ? z.strength : NULL;
    z.s.w.n = z.nw; z.s.w.px = z.px; z.s.w.py = z.py; z.s.w.nx = z.nx; z.s.w.ny = z.ny;
    z.s.w.vx = z.wvx; z.s.w.vy = z.wvy; z.s.w.fx = z.wfx; z.s.w.fy = z.wfy;
    if (flags & 8) { z.s.w.mode = z.wmode; z.s.w.mass = z.wmass; z.s.w.fext_x = z.wfex; z.s.w.fext_y = z.wfey; }
    z.s.c.cap = z.cap; z.s.c.i = z.ci; z.s.c.j = z.cj; z.s.c.bond = z.cb; z.s.c.ut = z.cut;
    z.s.broken_list = z.blist; z.s.broken_cap = z.bcap;
    {
        dem_params *q = &z.s.prm;
        double kn = fz_num(in, 10, 1e4);
        q->contact_kn = kn; q->contact_kt = 0.25 * kn;
        q->bond_kn = kn; q->bond_ks = 0.2 * kn; q->bond_kb = 0.2 * kn * r0 * r0;
        q->bond_tensile_strength = fz_chance(in, 200) ? fz_num(in, 0.01, 10) * kn * 1e-3 : HUGE_VAL;
        q->bond_shear_strength = fz_chance(in, 200) ? fz_num(in, 0.01, 10) * kn * 1e-3 : HUGE_VAL;
        q->restitution = fz_num(in, 0.1, 1);
        q->friction = fz_num(in, 0, 1); q->wall_friction = fz_num(in, 0, 1);
        q->local_damping = fz_num(in, 0, 0.9);
        q->skin = fz_num(in, 0.05, 0.5) * r0;
        if (flags & 16) {
            int what = fz_pick(in, 12);
            double v = fz_num(in, 0, 1);
            switch (what) {
            case 0: q->contact_kn = v; break;
            case 1: q->contact_kt = v; break;
            case 2: q->bond_ks = v; break;
            case 3: q->bond_kb = v; break;
            case 4: q->bond_lambda = v; break;
            case 5: q->viscous_damping = v; break;
            case 6: q->gravity_y = -v; break;
            case 7: q->rotation = fz_int(in, -1, 2); break;
            case 8: q->allow_large_dt = fz_int(in, -1, 2); break;
            case 9: q->restitution = v; break;
            case 10: q->skin = v; break;
            default: q->local_damping = v; break;
            }
        }
    }
    demz_work(&z, in);
    fz_note("dem: n %d, bonds %d, walls %d, cap %d, broken cap %d, flags %d", z.n, z.nb, z.nw, z.cap, z.bcap, flags);

    for (ops = 0; ops < 24 && fz_more(in); ++ops) {
        fz_snap sn;
        int op = fz_pick(in, 12), st;
        long where = -7;
        memset(&sn, 0, sizeof sn);
        switch (op) {
        case 0:
        case 1: /* the checks write nothing of the caller's */
            demz_keep(&sn, &z);
            st = op == 0 ? dem_check(&z.s, &where) : dem_check_unbonded(&z.s, &where);
            fz_note("%s -> %d at %ld", op == 0 ? "dem_check" : "dem_check_unbonded", st, where);
            FZ_ASSERT(st == DEM_OK ? where == -1 : where >= -1 && where < (z.n > z.nb ? (z.n > z.nw ? z.n : z.nw) : (z.nb > z.nw ? z.nb : z.nw)));
            FZ_SAME(&sn, "dem_check", st);
            break;
        case 2: /* bond at the present positions */
            demz_keep(&sn, &z);
            st = dem_bonds_init(&z.s);
            fz_note("dem_bonds_init -> %d", st);
            if (st == DEM_OK) {
                for (k = 0; k < z.s.b.n; ++k) FZ_ASSERT(z.rest[k] > 0 && fz_finite((double)z.rest[k]) && !z.broken[k]);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "dem_bonds_init", st);
            break;
        case 3: { /* dem_prepare: dem_check's statuses change nothing */
            int chk = dem_check(&z.s, NULL);
            demz_keep(&sn, &z);
            st = dem_prepare(&z.s);
            fz_note("dem_prepare -> %d (dem_check %d)", st, chk);
            if (chk != DEM_OK) {
                FZ_ASSERT(st == chk);
                FZ_SAME(&sn, "dem_prepare", st);
            } else {
                if (st == DEM_OK) demz_finite(&z);
                fz_drop(&sn);
            }
            break;
        }
        case 4:
        case 5: { /* steps */
            int steps = op == 4 ? 1 : fz_int(in, 1, 300);
            double dt = demz_dt(in, &z);
            for (k = 0; k < steps; ++k)
                if (demz_step(&z, dt) != DEM_OK) break;
            fz_note("dem: %d of %d steps, t %.17g, %ld broken", k, steps, z.s.t, z.s.n_broken_total);
            break;
        }
        case 6: { /* read-backs */
            dem_stats es;
            dem_bond_state bs;
            double dc = -3;
            int kb = fz_index(in, z.nb);
            demz_keep(&sn, &z);
            st = dem_get_stats(&z.s, &es);
            fz_note("dem_get_stats -> %d", st);
            st = dem_critical_dt(&z.s, &dc);
            fz_note("dem_critical_dt -> %d, %.17g", st, dc);
            FZ_ASSERT(st == DEM_OK ? dc > 0 : dc == -3);
            st = dem_bond_state_of(&z.s, kb, &bs);
            fz_note("dem_bond_state_of(%d) -> %d", kb, st);
            FZ_SAME(&sn, "a read-back", st);
            break;
        }
        case 7: { /* the host changes something */
            int what = fz_pick(in, 20), i2 = z.n ? fz_pick(in, z.n) : 0, k2 = z.nb ? fz_pick(in, z.nb) : 0;
            double v = fz_num(in, -1, 1);
            fz_note("dem host change %d at %d/%d: %.17g", what, i2, k2, v);
            switch (what) {
            case 0: if (z.n) z.x[i2] = DMR(v * 3); break;
            case 1: if (z.n) z.vy[i2] = DMR(v); break;
            case 2: if (z.n) z.rad[i2] = DMR(v); break;
            case 3: if (z.n) z.mass[i2] = DMR(v); break;
            case 4: if (z.n) z.inert[i2] = DMR(v); break;
            case 5: if (z.n) z.flag[i2] = (unsigned char)fz_u8(in); break;
            case 6: if (z.nb) z.bi[k2] = fz_index(in, z.n); break;
            case 7: if (z.nb) z.bj[k2] = fz_index(in, z.n); break;
            case 8: if (z.nb) z.broken[k2] = (unsigned char)fz_u8(in); break;
            case 9: if (z.nb) z.rest[k2] = DMR(v); break;
            case 10: if (z.cap) { int e = fz_pick(in, z.cap); z.ci[e] = fz_index(in, z.n); z.cj[e] = fz_chance(in, 128) ? fz_index(in, z.n) : -1 - fz_pick(in, z.nw + 2); z.cb[e] = fz_index(in, z.nb); } break;
            case 11: z.s.c.n = fz_int(in, -1, z.cap + 1); break;
            case 12: if (z.nw) z.ny[fz_pick(in, z.nw)] = DMR(v); break;
            case 13: if (z.nw) z.wvy[fz_pick(in, z.nw)] = DMR(v * 10); break;
            case 14: z.s.prm.contact_kn = fz_num(in, 0, 1e4); break;
            case 15: z.s.prm.skin = v; break;
            case 16: z.s.prm.allow_large_dt = fz_int(in, 0, 1); break;
            case 17: z.s.p.n = fz_int(in, 0, z.n); break;
            case 18: z.s.b.n = fz_int(in, 0, z.nb); break;
            default: if (z.n) z.fxe[i2] = DMR(v * 100); break;
            }
            break;
        }
        case 8: /* a new work block */
            demz_work(&z, in);
            fz_note("dem work %zu bytes at %p", z.s.work_bytes, z.s.work);
            break;
        case 9:
            demz_builders(in);
            break;
        case 10: { /* broken-bond list and contact capacity views */
            int what = fz_pick(in, 3);
            fz_note("dem list change %d", what);
            if (what == 0) z.s.broken_cap = fz_int(in, -1, z.bcap);
            if (what == 1) z.s.broken_list = z.s.broken_list ? NULL : z.blist;
            if (what == 2) z.s.c.cap = fz_int(in, 0, z.cap);
            break;
        }
        default: { /* bonds, check, prepare, a run: the normal path */
            st = dem_bonds_init(&z.s);
            if (st == DEM_OK) st = dem_prepare(&z.s);
            fz_note("dem set-up -> %d", st);
            if (st == DEM_OK) {
                double dt = demz_dt(in, &z);
                int steps = fz_int(in, 1, 300);
                for (k = 0; k < steps; ++k)
                    if (demz_step(&z, dt) != DEM_OK) break;
                fz_note("dem: %d of %d steps, t %.17g, %ld broken", k, steps, z.s.t, z.s.n_broken_total);
            }
            break;
        }
        }
    }
    free(z.x); free(z.y); free(z.vx); free(z.vy); free(z.th); free(z.om); free(z.fx); free(z.fy); free(z.tq);
    free(z.rad); free(z.mass); free(z.inert); free(z.fxe); free(z.fye); free(z.tqe); free(z.flag);
    free(z.bi); free(z.bj); free(z.blist); free(z.rest); free(z.ai); free(z.aj); free(z.strength); free(z.broken);
    free(z.px); free(z.py); free(z.nx); free(z.ny); free(z.wvx); free(z.wvy); free(z.wmass); free(z.wfex);
    free(z.wfey); free(z.wfx); free(z.wfy); free(z.wmode); free(z.ci); free(z.cj); free(z.cb); free(z.cut);
    free(z.raw);
}

/* =====================================================================================
   2. lbm.h: gas
   ===================================================================================== */

#define LZ_D 5

typedef struct lbmz {
    int nx, ny, nd, nobs;
    size_t n;
    unsigned char *type, *active;
    lbm_real *frac, *sigma, *oux, *ouy, *prof_x, *prof_y, *rho, *ux, *uy;
    int *owner, *obstacle;
    lbm_real *dx, *dy, *dr, *dvx, *dvy, *dom, *dfx, *dfy, *dtq, *amount, *excess;
    long *cell;
    lbm_real *dm;
    size_t cap;
    void *raw;
    double *hood;       /* lbm_sample_keep's record, hood_bytes long */
    size_t hood_bytes;
    int hood_clean;     /* 1: no host write since the last lbm_sample_keep that passed */
    lbm_grid g;
    lbm_disks d;
    /* lbm_psm_update: its block (traw + toff, tlen bytes) and a second frac / owner pair
       (alt: the update is given those) */
    unsigned char *traw;
    size_t toff, tlen;
    lbm_real *frac2;
    int *owner2;
    int alt;
    /* lbm_ibb_map: its links (arrays of icap entries) and its owner per cell */
    lbm_ibb ibb;
    size_t icap;
    int *iowner;
} lbmz;

/* the nine populations of cell c into f (NULL: only whether they can be read); 1 when read */
static int lbmz_pops(const lbmz *z, size_t c, lbm_real *f) {
    lbm_real tmp[9];
    return lbm_populations(&z->g, (long)c, f ? f : tmp) == LBM_OK;
}

static void lbmz_keep(fz_snap *sn, const lbmz *z) {
    int i;
    size_t bytes = z->n * sizeof(lbm_real);
    (void)i;
    if (z->g.work && lbm_cells(z->g.nx, z->g.ny) == z->n && z->g.work_bytes >= lbm_work_bytes(z->g.nx, z->g.ny)) {
        /* the populations and the layout's byte per cell, where THE WORK BLOCK keeps them */
        fz_keep(sn, "populations", z->g.work, lbm__part(z->g.nx, z->g.ny, LBM__P_PSM));
        fz_keep(sn, "layout mask", (const unsigned char *)z->g.work + lbm__part(z->g.nx, z->g.ny, LBM__P_MASK), z->n);
    }
    fz_keep(sn, "store", &z->g.store, sizeof z->g.store);
    fz_keep(sn, "outflow", z->g.outflow, sizeof z->g.outflow);
    fz_keep(sn, "outflow_y", z->g.outflow_y, sizeof z->g.outflow_y);
    fz_keep(sn, "added", &z->g.added, sizeof z->g.added);
    fz_keep(sn, "removed", &z->g.removed, sizeof z->g.removed);
    fz_keep(sn, "wall_force", z->g.wall_force, sizeof z->g.wall_force);
    fz_keep(sn, "steps", &z->g.steps, sizeof z->g.steps);
    fz_keep(sn, "ibb_mass", &z->g.ibb_mass, sizeof z->g.ibb_mass);
    fz_keep(sn, "type", z->type, z->n);
    fz_keep(sn, "frac", z->frac, bytes);
    fz_keep(sn, "owner", z->owner, z->n * sizeof(int));
    fz_keep(sn, "disk fx", z->dfx, (size_t)z->nd * sizeof(lbm_real));
    fz_keep(sn, "disk fy", z->dfy, (size_t)z->nd * sizeof(lbm_real));
    fz_keep(sn, "disk torque", z->dtq, (size_t)z->nd * sizeof(lbm_real));
    fz_keep(sn, "excess", z->excess, (size_t)z->nd * sizeof(lbm_real));
}

static int lbmz_attached(const lbmz *z);

/* A step may bring the block's layout up to date with the present cell types and edges
   before it finds that it fails (lbm.h, STABILITY AND FAILED STEPS): the bytes move, no
   value does. So around lbm_step the populations are kept as the host reads them
   (lbm_populations of every cell) and the layout only by whether it is odd; the rest as
   lbmz_keep keeps it. */
static lbm_real *lbmz_values(const lbmz *z) {
    size_t c;
    lbm_real *f = (lbm_real *)calloc(z->n * 9 + 1, sizeof *f);
    if (!f) abort();
    for (c = 0; lbmz_attached(z) && c < z->n; ++c) lbm_populations(&z->g, (long)c, f + 9 * c);
    f[9 * z->n] = (lbm_real)z->g.store.odd;
    return f;
}
static void lbmz_keep_step(fz_snap *sn, const lbmz *z, lbm_real **values) {
    fz_snap all;
    int i;
    memset(&all, 0, sizeof all);
    lbmz_keep(&all, z);
    for (i = 0; i < all.k; ++i) /* every region but the raw layout */
        if (strcmp(all.name[i], "populations") && strcmp(all.name[i], "layout mask") && strcmp(all.name[i], "store"))
            fz_keep(sn, all.name[i], all.p[i], all.n[i]);
    fz_drop(&all);
    *values = lbmz_values(z);
}
static void lbmz_same_step(fz_snap *sn, const lbmz *z, lbm_real *values, int line, const char *call, int st) {
    lbm_real *now = lbmz_values(z);
    if (memcmp(values, now, (z->n * 9 + 1) * sizeof *now) != 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s returned %d but changed the populations (as lbm_populations reads them)", call, st);
        fz_fail(line, msg);
    }
    free(now);
    fz_same(sn, line, call, st);
}

static int lbmz_attached(const lbmz *z) {
    return z->g.work && (size_t)z->g.nx * (size_t)z->g.ny == z->n && z->g.work_bytes >= lbm_work_bytes(z->nx, z->ny) &&
           lbmz_pops(z, 0, NULL);
}

static int lbmz_fluidlike(const lbmz *z, size_t c) {
    int t = z->g.type ? z->g.type[c] : LBM_FLUID;
    return t == LBM_FLUID || t == LBM_POROUS || t == LBM_PARTIAL;
}

/* every population of the fluid-like cells finite (what lbm_check asks; the host
   may have written anything into a solid cell's) */
static int lbmz_state_finite(const lbmz *z) {
    size_t c;
    int i;
    if (!lbmz_attached(z)) return 1;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[9];
        if (!lbmz_fluidlike(z, c) || !lbmz_pops(z, c, f)) continue;
        for (i = 0; i < 9; ++i)
            if (!fz_finite((double)f[i])) return 0;
    }
    return 1;
}

/* after an OK call that writes populations: every population of a fluid-like cell
   and every budget finite */
static void lbmz_finite(const lbmz *z, int forces) {
    size_t c;
    int i;
    if (!lbmz_attached(z)) return;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[9];
        if (!lbmz_fluidlike(z, c) || !lbmz_pops(z, c, f)) continue;
        for (i = 0; i < 9; ++i)
            if (!fz_finite((double)f[i])) {
                fz_note("population %d of cell %zu is %g", i, c, (double)f[i]);
                FZ_ASSERT(fz_finite((double)f[i]));
            }
    }
    FZ_ASSERT(fz_finite(z->g.outflow[0]) && fz_finite(z->g.outflow[1]));
    FZ_ASSERT(fz_finite(z->g.outflow_y[0]) && fz_finite(z->g.outflow_y[1]));
    FZ_ASSERT(fz_finite(z->g.added) && fz_finite(z->g.removed));
    FZ_ASSERT(fz_finite(z->g.wall_force[0]) && fz_finite(z->g.wall_force[1]));
    if (forces && z->g.disks)
        for (i = 0; i < z->g.disks->n; ++i)
            FZ_ASSERT(fz_finite((double)z->g.disks->fx[i]) && fz_finite((double)z->g.disks->fy[i]) &&
                      fz_finite((double)z->g.disks->torque[i]));
}

/* the largest |f| (the fast kernel's documented limit: densities within a factor
   ~2 of the largest lbm_real may overflow without a status) */
static double lbmz_fmax(const lbmz *z) {
    double m = 0;
    size_t c;
    int i;
    if (!lbmz_attached(z)) return 0;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[9];
        if (!lbmz_pops(z, c, f)) continue;
        for (i = 0; i < 9; ++i) {
            double v = fabs((double)f[i]);
            if (!(v <= m)) m = v;
        }
    }
    return m;
}

static void lbmz_edge(fz_in *in, lbm_edge *e, const lbm_real *prof) {
    static const int kinds[] = {LBM_EDGE_PERIODIC, LBM_EDGE_VELOCITY, LBM_EDGE_PRESSURE, LBM_EDGE_OUTFLOW};
    *e = lbm_default_edge();
    e->kind = fz_chance(in, 248) ? kinds[fz_pick(in, 4)] : fz_int(in, -1, 5);
    e->rho = LBR(fz_num(in, 0.9, 1.1));
    e->ux = LBR(fz_num(in, -0.05, 0.05));
    e->uy = LBR(fz_num(in, -0.05, 0.05));
    if (fz_chance(in, 32)) { e->ux_profile = prof; e->uy_profile = prof; }
}

/* ---- lbm_psm_update and lbm_ibb_map ------------------------------------------------ */

/* lbm_psm_update's block kept from call to call (as a host keeps it): z->traw + z->toff,
   z->tlen bytes (toff 0 or 8: aligned to a double either way). A new block: the old one
   freed, the new one at exactly its length, zero-filled, or filled with other bytes (a
   header that matches nothing: the call maps in full). */
static void lbmz_track_new(lbmz *z, fz_in *in) {
    size_t need = lbm_psm_track_bytes(z->g.nx, z->g.ny, z->d.n), len = need;
    int fill = fz_chance(in, 200) ? 0 : fz_chance(in, 128) ? 0xff : (int)fz_u8(in);
    if (fz_chance(in, 32)) len = need + (size_t)fz_pick(in, 64);
    else if (fz_chance(in, 8) && need > 0) len = need - 1 - (size_t)fz_pick(in, need > 64 ? 64 : (int)need);
    free(z->traw);
    z->toff = fz_chance(in, 192) ? 0 : 8;
    z->tlen = len;
    z->traw = (unsigned char *)malloc(z->toff + len + 1);
    if (!z->traw) abort();
    memset(z->traw, fill, z->toff + len + 1);
    fz_note("lbm_psm_update block: %zu bytes (%zu needed) at offset %zu, filled with %d", len, need, z->toff, fill);
}
/* the block zeroed: what the host does after lbm_psm_map, or after it wrote frac or owner */
static void lbmz_track_zero(lbmz *z) {
    if (z->traw) memset(z->traw, 0, z->toff + z->tlen + 1);
}

/* lbm_psm_map from scratch, on copies of the types the call was given (the same disks and
   grid), against what lbm_psm_update left: type, frac and owner equal byte for byte;
   the cells past the grid (a grid attached smaller than the arrays) untouched */
static void lbmz_psm_oracle(const lbmz *z, const unsigned char *type0, const lbm_real *frac0, const int *owner0,
                            const unsigned char *type, const lbm_real *frac, const int *owner) {
    size_t gn = lbm_cells(z->g.nx, z->g.ny), c, bad = 0;
    unsigned char *t = (unsigned char *)fz_alloc(z->n, 1);
    lbm_real *f = (lbm_real *)fz_alloc(z->n, sizeof(lbm_real));
    int *o = (int *)fz_alloc(z->n, sizeof(int)), st;
    lbm_grid g2 = z->g;
    memcpy(t, type0, z->n);
    g2.type = t;
    st = lbm_psm_map(&g2, &z->d, t, f, o);
    if (st != LBM_OK) {
        fz_note("lbm_psm_map on the copies -> %d", st);
        FZ_ASSERT(st == LBM_OK); /* the same arguments as the update's, which passed */
    }
    FZ_ASSERT(gn <= z->n);
    for (c = 0; c < gn; ++c)
        if (t[c] != type[c] || memcmp(f + c, frac + c, sizeof *f) || o[c] != owner[c]) {
            if (bad++ < 8)
                fz_note("cell %zu (%zu, %zu): update type %d frac %.17g owner %d, map type %d frac %.17g owner %d", c,
                        c % (size_t)z->g.nx, c / (size_t)z->g.nx, type[c], (double)frac[c], owner[c], t[c],
                        (double)f[c], o[c]);
        }
    if (bad) fz_fail(__LINE__, "lbm_psm_update differs from lbm_psm_map from scratch");
    FZ_ASSERT(memcmp(type + gn, type0 + gn, z->n - gn) == 0);
    FZ_ASSERT(memcmp(frac + gn, frac0 + gn, (z->n - gn) * sizeof *frac) == 0);
    FZ_ASSERT(memcmp(owner + gn, owner0 + gn, (z->n - gn) * sizeof *owner) == 0);
    free(t);
    free(f);
    free(o);
}

/* One lbm_psm_update: with the kept block most of the time, else a faulty one (missing,
   short, misaligned: refused). OK: equal to lbm_psm_map from scratch (lbmz_psm_oracle), the
   grid's views set; refused: nothing of the caller's changed, the block included. */
static void lbmz_update(lbmz *z, fz_in *in) {
    lbm_real *frac = z->alt ? z->frac2 : z->frac;
    int *owner = z->alt ? z->owner2 : z->owner;
    unsigned char *blk = z->traw ? z->traw + z->toff : NULL, *type0;
    size_t len = z->tlen, need = lbm_psm_track_bytes(z->g.nx, z->g.ny, z->d.n);
    lbm_real *frac0;
    int *owner0, v = fz_u8(in) < 236 ? 0 : 1 + fz_pick(in, 3), st;
    fz_snap sn;
    memset(&sn, 0, sizeof sn);
    if (v == 1) blk = NULL;
    if (v == 2) len = need > 0 ? need - 1 - (size_t)fz_pick(in, need > 16 ? 16 : (int)need) : 0;
    if (v == 3 && blk) { blk += 1 + fz_pick(in, 7); len = len > 8 ? len - 8 : 0; }
    type0 = (unsigned char *)fz_alloc(z->n, 1);
    frac0 = (lbm_real *)fz_alloc(z->n, sizeof(lbm_real));
    owner0 = (int *)fz_alloc(z->n, sizeof(int));
    memcpy(type0, z->type, z->n);
    memcpy(frac0, frac, z->n * sizeof *frac);
    memcpy(owner0, owner, z->n * sizeof *owner);
    lbmz_keep(&sn, z);
    fz_keep(&sn, "frac2", z->frac2, z->n * sizeof(lbm_real));
    fz_keep(&sn, "owner2", z->owner2, z->n * sizeof(int));
    fz_keep(&sn, "the block", z->traw, z->traw ? z->toff + z->tlen + 1 : 0);
    fz_keep(&sn, "g.disks", &z->g.disks, sizeof z->g.disks);
    fz_keep(&sn, "g.psm_frac", &z->g.psm_frac, sizeof z->g.psm_frac);
    fz_keep(&sn, "g.psm_owner", &z->g.psm_owner, sizeof z->g.psm_owner);
    st = lbm_psm_update(&z->g, &z->d, z->g.type ? z->type : NULL, frac, owner, blk, len);
    if (st == LBM_OK) {
        int q, cnt[4] = {0, 0, 0, 0}, clear = 0;
        FZ_ASSERT(blk && len >= need && need > 0 && ((uintptr_t)blk % sizeof(double)) == 0);
        FZ_ASSERT(z->g.disks == &z->d && z->g.psm_frac == frac && z->g.psm_owner == owner);
        for (q = 0; q < z->d.n; ++q) {
            unsigned mv = blk[lbm__track_part(z->g.nx, z->g.ny, z->d.n, LBM__TK_MOVED) + (size_t)q];
            double tc;
            memcpy(&tc, blk + lbm__track_part(z->g.nx, z->g.ny, z->d.n, LBM__TK_CLEAR) + (size_t)q * sizeof tc, sizeof tc);
            if (mv < 4) cnt[mv]++;
            clear += tc > 0;
        }
        fz_note("lbm_psm_update(%s, %zu of %zu bytes, area %d, periodic %d %d, %d x %d, %d disks) -> 0; disks "
                "kept %d, recomputed %d, moved here %d, by the list %d; %d with a clearance",
                z->alt ? "frac2" : "frac", len, need, z->g.psm_area, lbm__xperiodic(&z->g), lbm__yperiodic(&z->g),
                z->g.nx, z->g.ny, z->d.n, cnt[0], cnt[1], cnt[2], cnt[3], clear);
        lbmz_psm_oracle(z, type0, frac0, owner0, z->type, frac, owner);
        fz_drop(&sn);
    } else {
        fz_note("lbm_psm_update(variant %d, %zu of %zu bytes) -> %d", v, len, need, st);
        FZ_SAME(&sn, "lbm_psm_update", st);
    }
    free(type0);
    free(frac0);
    free(owner0);
}

/* the next lbm_real up or down from v */
static lbm_real lbmz_ulp(lbm_real v, int up) {
    if (sizeof(lbm_real) < sizeof(double)) return (lbm_real)nextafterf((float)v, up ? HUGE_VALF : -HUGE_VALF);
    if (sizeof(lbm_real) == sizeof(double)) return (lbm_real)nextafter((double)v, up ? HUGE_VAL : -HUGE_VAL);
    return (lbm_real)nextafterl((long double)v, up ? HUGE_VALL : -HUGE_VALL);
}

/* the sub-cell centre ((2m + 1)/16 on each axis) nearest t */
static double lbmz_subcentre(double t) { return (2 * floor(8 * t) + 1) / 16; }

/* The fuzzer moves the disks between updates: mostly by 1e-6 .. 1/16 of a cell (where
   the clearance and the nearest sub-centres decide), or so that a sub-centre lies on or
   within rounding of a circle, or a box right at a period's locality threshold
   (ceil(X + R) - floor(X - R) + 3 = n: lbm__psm_local), else far, by whole periods, by
   an ulp, or a new radius. */
static void lbmz_move(lbmz *z, fz_in *in) {
    int kind = fz_pick(in, 20), one = fz_chance(in, 160), k0 = z->nd ? fz_pick(in, z->nd) : 0, k;
    for (k = 0; k < z->nd; ++k) {
        double X = (double)z->dx[k], Y = (double)z->dy[k], R = (double)z->dr[k], a, th;
        static const double nudge[] = {0, 0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 4e-7, -4e-7};
        if (one && k != k0) continue;
        if (kind < 9) { /* a tiny move: 1e-6 .. 1/16 of a cell, log-uniform, now and then with the radius */
            a = 1e-6 * pow(62500.0, (double)fz_u16(in) / 65535.0);
            th = 6.283185307179586 * (double)fz_u16(in) / 65536.0;
            X += a * cos(th);
            Y += a * sin(th);
            if (fz_chance(in, 32)) R += a * ((double)fz_u8(in) / 128.0 - 1);
        } else if (kind < 12) { /* a sub-centre on the circle (or within a nudge of it) */
            double e = nudge[fz_pick(in, 10)], sx, sy, ddx, ddy, dd;
            th = 6.283185307179586 * (double)fz_u16(in) / 65536.0;
            sx = lbmz_subcentre(X + R * cos(th));
            sy = lbmz_subcentre(Y + R * sin(th));
            ddx = sx - X;
            ddy = sy - Y;
            dd = sqrt(ddx * ddx + ddy * ddy);
            if (kind == 9 || !(dd > 0)) R = dd + e; /* the radius through it */
            else { /* the centre moved so that the circle passes through it */
                X = sx - (R + e) * ddx / dd;
                Y = sy - (R + e) * ddy / dd;
            }
        } else if (kind < 14) { /* a box at the locality threshold of x (12) or y (13) */
            int n = kind == 12 ? z->g.nx : z->g.ny, lo = fz_int(in, -2, n + 2);
            double e = nudge[fz_pick(in, 10)], e2 = fz_chance(in, 128) ? e : nudge[fz_pick(in, 10)];
            if (n >= 4) {
                /* X - R = lo + e, X + R = lo + n - 3 - e2: ceil - floor + 3 = n (or one more) */
                R = (n - 3 - e - e2) / 2;
                if (kind == 12) X = lo + e + R;
                else Y = lo + e + R;
            }
        } else if (kind == 14) { /* far */
            X = fz_num(in, -1, z->g.nx + 1);
            Y = fz_num(in, -1, z->g.ny + 1);
        } else if (kind == 15) { /* whole periods */
            X += z->g.nx * fz_int(in, -3, 3);
            Y += z->g.ny * fz_int(in, -3, 3);
        } else if (kind == 16) { /* an ulp of the real type */
            if (fz_chance(in, 128)) z->dx[k] = lbmz_ulp(z->dx[k], fz_chance(in, 128));
            else z->dr[k] = lbmz_ulp(z->dr[k], fz_chance(in, 128));
            continue;
        } else if (kind == 17) { /* a new radius */
            R = fz_chance(in, 200) ? fz_num(in, 0, 3) : R * (1 + fz_num(in, -1e-3, 1e-3));
        } else { /* a move of up to a cell */
            X += fz_num(in, -1, 1);
            Y += fz_num(in, -1, 1);
        }
        z->dx[k] = LBR(X);
        z->dy[k] = LBR(Y);
        z->dr[k] = LBR(R);
    }
}

/* lbm_ibb_map's arrays at exactly cap entries (save 2 cap), the links kept so far copied over */
static void lbmz_ibb_alloc(lbmz *z, long cap) {
    lbm_ibb o = z->ibb;
    size_t m = (size_t)(cap > 0 ? cap : 0), keep = (size_t)(o.n > 0 ? o.n : 0);
    if (keep > m) keep = m;
    if (keep > z->icap) keep = z->icap;
    z->ibb.cell = (long *)fz_alloc(m, sizeof(long));
    z->ibb.dir = (unsigned char *)fz_alloc(m, 1);
    z->ibb.q = (lbm_real *)fz_alloc(m, sizeof(lbm_real));
    z->ibb.disk = (int *)fz_alloc(m, sizeof(int));
    z->ibb.save = (lbm_real *)fz_alloc(2 * m, sizeof(lbm_real));
    if (o.cell) {
        memcpy(z->ibb.cell, o.cell, keep * sizeof(long));
        memcpy(z->ibb.dir, o.dir, keep);
        memcpy(z->ibb.q, o.q, keep * sizeof(lbm_real));
        memcpy(z->ibb.disk, o.disk, keep * sizeof(int));
    }
    free(o.cell); free(o.dir); free(o.q); free(o.disk); free(o.save);
    z->icap = m;
    z->ibb.cap = cap;
    if (z->ibb.n > (long)keep) z->ibb.n = (long)keep;
}

/* offset r of a cell from a centre on an axis of n cells, the nearest image when periodic
   (in [-n/2, n/2): of two images equally near, the one below, as lbm.h takes it) */
static double lbmz_near(double r, int n, int periodic) {
    if (!periodic) return r;
    if (!(fabs(r) <= n)) r = fmod(r, (double)n);
    if (r >= 0.5 * n) r -= n;
    else if (r < -0.5 * n) r += n;
    return r;
}
/* the centre X wrapped into [0, n) on a periodic axis (exactly: fmod) */
static double lbmz_wrap(double X, int n, int periodic) {
    if (!periodic || (X >= 0 && X < n)) return X;
    X = fmod(X, (double)n);
    if (X < 0) X += n;
    return X < n ? X : 0;
}
/* the cell beside c along direction i (-1 beyond a non-periodic edge) */
static long lbmz_beside(const lbm_grid *g, long c, int i) {
    int x = (int)(c % g->nx) + lbm_cx(i), y = (int)(c / g->nx) + lbm_cy(i);
    if (x < 0 || x >= g->nx) {
        if (!lbm__xperiodic(g)) return -1;
        x = (x + g->nx) % g->nx;
    }
    if (y < 0 || y >= g->ny) {
        if (!lbm__yperiodic(g)) return -1;
        y = (y + g->ny) % g->ny;
    }
    return (long)x + (long)g->nx * (long)y;
}
/* where cell c lies in disk q's box (lbm_ibb_map's order: row, then column, from the box's
   lowest row and leftmost column, floor(X - r) - 2 of the wrapped centre on a periodic axis) */
/* index x of a periodic axis of n cells counted from the box's first cell, floor(X - R) - 2
   of the centre X wrapped into [0, n) */
static double lbmz_box_axis(double x, double X, double R, double n) {
    X = fmod(X, n);
    if (X < 0) X += n;
    if (!(X < n)) X = 0;
    x = fmod(x - (floor(X - R) - 2), n);
    return x < 0 ? x + n : x;
}
static double lbmz_box_key(const lbmz *z, long c, int q) {
    double x = (double)(c % z->g.nx), y = (double)(c / z->g.nx), R = (double)z->dr[q], nx = z->g.nx, ny = z->g.ny;
    if (lbm__xperiodic(&z->g)) x = lbmz_box_axis(x, (double)z->dx[q], R, nx);
    if (lbm__yperiodic(&z->g)) y = lbmz_box_axis(y, (double)z->dy[q], R, ny);
    return y * nx + x;
}
/* |cell c - centre of disk q| - r (nearest images), and the offsets */
static double lbmz_gap(const lbmz *z, long c, int q, double *ox, double *oy) {
    int xp = lbm__xperiodic(&z->g), yp = lbm__yperiodic(&z->g);
    *ox = lbmz_near((double)(c % z->g.nx) - lbmz_wrap((double)z->dx[q], z->g.nx, xp), z->g.nx, xp);
    *oy = lbmz_near((double)(c / z->g.nx) - lbmz_wrap((double)z->dy[q], z->g.ny, yp), z->g.ny, yp);
    return sqrt(*ox * *ox + *oy * *oy) - (double)z->dr[q];
}
static double lbmz_sum_mass(const lbmz *z, double *abs_sum) {
    double m = 0, a = 0;
    size_t c;
    int i;
    for (c = 0; lbmz_attached(z) && c < z->n; ++c) {
        lbm_real f[9];
        if (!lbmz_fluidlike(z, c) || !lbmz_pops(z, c, f)) continue;
        for (i = 0; i < 9; ++i) { m += (double)f[i]; a += fabs((double)f[i]); }
    }
    *abs_sum = a;
    return m;
}

/* After an OK lbm_ibb_map (INTERPOLATED BOUNCE-BACK, its doc block): a cell it owns is
   LBM_SOLID with its centre inside its disk, the first disk that covers it; no LBM_FLUID
   cell has its centre inside a disk; cells of other types and unowned are left alone; each
   link goes from a fluid-like cell to a cell its disk owns, with q in [0, 1] putting the wall
   on the circle, the list ordered by disk, cell, direction; and (disks narrower than half a
   period) every cut link from a fluid-like cell outside the disk is listed. Tolerances:
   centres within tol of a circle are not judged. */
static void lbmz_ibb_oracle(const lbmz *z, const unsigned char *type0, const int *iowner0) {
    const lbm_ibb *b = &z->ibb;
    size_t gn = lbm_cells(z->g.nx, z->g.ny);
    long c, k;
    int q, i, xp = lbm__xperiodic(&z->g), yp = lbm__yperiodic(&z->g);
    double tol = 1e-9 * (z->g.nx + z->g.ny + 8), tolq = (sizeof(lbm_real) < sizeof(double) ? 1e-5 : 1e-9) * (z->g.nx + z->g.ny + 8);
    FZ_ASSERT(b->n >= 0 && b->n <= b->cap && b->disks == &z->d);
    for (c = 0; c < (long)gn; ++c) {
        int o = z->iowner[c];
        double ox, oy;
        FZ_ASSERT(o >= -1 && o < z->d.n);
        if (o >= 0) {
            FZ_ASSERT(z->type[c] == LBM_SOLID);
            FZ_ASSERT(lbmz_gap(z, c, o, &ox, &oy) < tol);
            for (q = 0; q < o; ++q)
                if (lbmz_gap(z, c, q, &ox, &oy) < -tol) {
                    fz_note("cell %ld (type %d, owner %d before) owned by disk %d, inside disk %d (%.17g, %.17g, r "
                            "%.17g): offsets %.17g, %.17g", c, type0[c], iowner0[c], o, q, (double)z->dx[q],
                            (double)z->dy[q], (double)z->dr[q], ox, oy);
                    fz_fail(__LINE__, "a cell lbm_ibb_map owns is owned by the first disk covering it");
                }
        } else {
            if (z->type[c] == LBM_FLUID)
                for (q = 0; q < z->d.n; ++q)
                    if (lbmz_gap(z, c, q, &ox, &oy) < -tol) {
                        fz_note("cell %ld (type %d, owner %d before) inside disk %d (%.17g, %.17g, r %.17g): "
                                "offsets %.17g, %.17g", c, type0[c], iowner0[c], q, (double)z->dx[q],
                                (double)z->dy[q], (double)z->dr[q], ox, oy);
                        fz_fail(__LINE__, "an LBM_FLUID cell inside a disk after lbm_ibb_map");
                    }
            if (iowner0[c] == -1) FZ_ASSERT(z->type[c] == type0[c]);
            else FZ_ASSERT(z->type[c] == LBM_FLUID);
        }
        if (iowner0[c] == -1 && o >= 0) FZ_ASSERT(type0[c] == LBM_FLUID);
    }
    for (k = 0; k < b->n; ++k) {
        long cc = b->cell[k], s;
        int d = b->dir[k], w = b->disk[k];
        double px, py, qq = (double)b->q[k], ox, oy;
        FZ_ASSERT(cc >= 0 && cc < (long)gn && d >= 1 && d <= 8 && w >= 0 && w < z->d.n);
        FZ_ASSERT(lbmz_fluidlike(z, (size_t)cc) && qq >= 0 && qq <= 1);
        s = lbmz_beside(&z->g, cc, d);
        FZ_ASSERT(s >= 0 && z->iowner[s] == w);
        if (k > 0 && !(b->disk[k - 1] < w || (b->disk[k - 1] == w && (lbmz_box_key(z, b->cell[k - 1], w) < lbmz_box_key(z, cc, w) ||
                                                                     (b->cell[k - 1] == cc && b->dir[k - 1] < d))))) {
            fz_note("link %ld: disk %d cell %ld dir %d after disk %d cell %ld dir %d (disk at %.17g, %.17g, r %.17g; "
                    "periodic %d %d)", k, w, cc, d, b->disk[k - 1], b->cell[k - 1], b->dir[k - 1], (double)z->dx[w],
                    (double)z->dy[w], (double)z->dr[w], xp, yp);
            fz_fail(__LINE__, "lbm_ibb_map's links ordered by disk, then row and column of its box, then direction");
        }
        lbmz_gap(z, s, w, &ox, &oy); /* the wall at q: on the circle of the image holding the solid cell */
        px = ox - lbm_cx(d) + qq * lbm_cx(d);
        py = oy - lbm_cy(d) + qq * lbm_cy(d);
        if (!(fabs(sqrt(px * px + py * py) - (double)z->dr[w]) <= tolq)) {
            fz_note("link %ld: cell %ld dir %d disk %d q %.17g: the wall %.17g from the centre, r %.17g", k, cc, d, w, qq,
                    sqrt(px * px + py * py), (double)z->dr[w]);
            FZ_ASSERT(fabs(sqrt(px * px + py * py) - (double)z->dr[w]) <= tolq);
        }
    }
    for (c = 0; c < (long)gn; ++c) { /* every link cut, for disks narrower than half a period */
        if (!lbmz_fluidlike(z, (size_t)c)) continue;
        for (i = 1; i < 9; ++i) {
            long s = lbmz_beside(&z->g, c, i), found = 0;
            double ox, oy, R, gs;
            int w;
            if (s < 0 || (w = z->iowner[s]) < 0) continue;
            R = (double)z->dr[w];
            if ((xp && !(R + 2 < 0.5 * z->g.nx)) || (yp && !(R + 2 < 0.5 * z->g.ny))) continue;
            gs = lbmz_gap(z, s, w, &ox, &oy);
            if (!(gs < -tol) || !(lbmz_gap(z, c, w, &ox, &oy) > tol)) continue;
            for (k = 0; k < b->n && !found; ++k) found = b->cell[k] == c && b->dir[k] == i && b->disk[k] == w;
            if (!found) {
                fz_note("cell %ld dir %d into disk %d's cell %ld: no link", c, i, w, s);
                FZ_ASSERT(found);
            }
        }
    }
}

/* One lbm_ibb_map (its own owner array, the grid's types): the links' arrays at lbm_ibb_
   capacity entries most of the time, else short or missing; refused: nothing changed (the
   populations as lbm_populations reads them); OK: lbmz_ibb_oracle, the populations and
   ibb_mass finite, and the mass of the fluid-like cells changed by what ibb_mass took. */
static void lbmz_ibb(lbmz *z, fz_in *in) {
    size_t need = lbm_ibb_capacity(&z->g, &z->d);
    long cap = (long)need;
    int v = fz_u8(in) < 224 ? 0 : 1 + fz_pick(in, 4), st, fin0 = lbmz_state_finite(z), drop = -1, whole, bad = -1, was = -1;
    unsigned char *type0 = (unsigned char *)fz_alloc(z->n, 1);
    int *iowner0 = (int *)fz_alloc(z->n, sizeof(int));
    double mass0 = 0, abs0 = 0, ibb0 = z->g.ibb_mass, fmax = lbmz_fmax(z);
    lbm_real *values;
    void *hold = NULL;
    fz_snap sn;
    memset(&sn, 0, sizeof sn);
    if (v == 1) cap = need > 0 ? (long)need - 1 - fz_pick(in, 8) : -1;
    if (v == 2) cap = (long)need + fz_pick(in, 16);
    if (cap != z->ibb.cap || !z->ibb.cell) lbmz_ibb_alloc(z, cap);
    if (v == 3) { /* an array missing */
        drop = fz_pick(in, 5);
        if (drop == 0) { hold = z->ibb.cell; z->ibb.cell = NULL; }
        if (drop == 1) { hold = z->ibb.dir; z->ibb.dir = NULL; }
        if (drop == 2) { hold = z->ibb.q; z->ibb.q = NULL; }
        if (drop == 3) { hold = z->ibb.disk; z->ibb.disk = NULL; }
        if (drop == 4) { hold = z->ibb.save; z->ibb.save = NULL; }
    }
    if (v == 4 && z->n) { /* the host writes an owner (refused unless it names an LBM_SOLID cell or -1) */
        bad = fz_pick(in, (int)(z->n < 256 ? z->n : 256));
        was = z->iowner[bad];
        z->iowner[bad] = fz_index(in, z->nd + 1);
        if (z->iowner[bad] > INT_MIN) z->iowner[bad] -= 1; /* -1 .. nd - 1, or far outside */
    }
    z->ibb.order = fz_chance(in, 248) ? 1 + fz_pick(in, 2) : fz_int(in, -1, 3);
    memcpy(type0, z->type, z->n);
    memcpy(iowner0, z->iowner, z->n * sizeof(int));
    whole = lbmz_attached(z); /* the populations readable (not after an attach at another size) */
    if (whole && fin0 && fmax < 1e100) mass0 = lbmz_sum_mass(z, &abs0);
    lbmz_keep_step(&sn, z, &values);
    fz_keep(&sn, "ibb owner", z->iowner, z->n * sizeof(int));
    fz_keep(&sn, "ibb", &z->ibb, sizeof z->ibb);
    fz_keep(&sn, "ibb cell", z->ibb.cell, z->icap * sizeof(long));
    fz_keep(&sn, "ibb dir", z->ibb.dir, z->icap);
    fz_keep(&sn, "ibb q", z->ibb.q, z->icap * sizeof(lbm_real));
    fz_keep(&sn, "ibb disk", z->ibb.disk, z->icap * sizeof(int));
    fz_keep(&sn, "ibb save", z->ibb.save, 2 * z->icap * sizeof(lbm_real));
    fz_keep(&sn, "ibb_mass", &z->g.ibb_mass, sizeof z->g.ibb_mass);
    st = lbm_ibb_map(&z->g, &z->d, z->g.type ? z->type : NULL, z->iowner, &z->ibb);
    fz_note("lbm_ibb_map(cap %ld of %zu, variant %d) -> %d: %ld links", z->ibb.cap, need, v, st, z->ibb.n);
    if (st == LBM_OK) {
        FZ_ASSERT(v != 1 && v != 3 && (size_t)z->ibb.cap >= need);
        if (lbm_cells(z->g.nx, z->g.ny) == z->n) lbmz_ibb_oracle(z, type0, iowner0);
        /* within the step's documented limit (populations below ~1/100 of the largest real) */
        int sane = fin0 && fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX) && fabs(ibb0) < 0.01 * DBL_MAX;
        if (sane && !fz_finite(z->g.ibb_mass)) fz_note("ibb_mass %g from %g; largest population %g", z->g.ibb_mass, ibb0, fmax);
        FZ_ASSERT(!sane || fz_finite(z->g.ibb_mass));
        if (sane) lbmz_finite(z, 0);
        if (whole && fin0 && fmax < 1e100) { /* the masses covered and refilled: in ibb_mass (to round-off of its size) */
            double abs1, mass1 = lbmz_sum_mass(z, &abs1), tolm = (sizeof(lbm_real) < sizeof(double) ? 1e-6 : 1e-12);
            double dm = mass1 - mass0, di = z->g.ibb_mass - ibb0;
            if (!(fabs(dm - di) <= tolm * (abs0 + abs1 + fabs(ibb0) + 1))) {
                size_t c;
                fz_note("fluid mass changed by %.17g, ibb_mass by %.17g (from %.17g)", dm, di, ibb0);
                for (c = 0; c < z->n; ++c) {
                    lbm_real f[9];
                    int i;
                    double m = 0;
                    if (lbmz_pops(z, c, f)) for (i = 0; i < 9; ++i) m += (double)f[i];
                    if (type0[c] != z->type[c] || iowner0[c] != z->iowner[c])
                        fz_note("cell %zu: type %d -> %d, owner %d -> %d, mass now %.17g", c, type0[c], z->type[c],
                                iowner0[c], z->iowner[c], m);
                }
                FZ_ASSERT(fabs(dm - di) <= tolm * (abs0 + abs1 + fabs(ibb0) + 1));
            }
        }
        fz_drop(&sn);
        free(values);
        if (fz_chance(in, 128)) z->g.ibb = &z->ibb;
    } else {
        lbmz_same_step(&sn, z, values, __LINE__, "lbm_ibb_map", st);
        free(values);
        if (bad >= 0) z->iowner[bad] = was; /* the host puts it back */
    }
    if (drop == 0) z->ibb.cell = (long *)hold;
    if (drop == 1) z->ibb.dir = (unsigned char *)hold;
    if (drop == 2) z->ibb.q = (lbm_real *)hold;
    if (drop == 3) z->ibb.disk = (int *)hold;
    if (drop == 4) z->ibb.save = (lbm_real *)hold;
    free(type0);
    free(iowner0);
}

/* ext (the first byte): 0, ops 0 .. 13 (the inputs of tests/fuzz_api_cases read as they were
   written); 1, also 14 .. 17 (lbm_psm_update, lbm_ibb_map); 2, those on grids up to 24 x 24 */
static void lbmz_run(fz_in *in, int ext) {
    lbmz z;
    int i, ops, flags;
    size_t c;
    memset(&z, 0, sizeof z);
    z.nx = fz_int(in, 1, ext > 1 ? 24 : 10); /* ext 2: disks whose box is narrower than a period, too */
    z.ny = fz_int(in, 1, ext > 1 ? 24 : 10);
    z.n = (size_t)z.nx * (size_t)z.ny;
    z.nd = fz_int(in, 0, LZ_D);
    z.nobs = fz_int(in, 0, 3);
#define LZ_ALLOC(p, cnt, T) (p) = (T *)fz_alloc((size_t)(cnt), sizeof(T))
    LZ_ALLOC(z.type, z.n, unsigned char); LZ_ALLOC(z.frac, z.n, lbm_real); LZ_ALLOC(z.owner, z.n, int);
    LZ_ALLOC(z.sigma, z.n, lbm_real); LZ_ALLOC(z.obstacle, z.n, int);
    LZ_ALLOC(z.rho, z.n, lbm_real); LZ_ALLOC(z.ux, z.n, lbm_real); LZ_ALLOC(z.uy, z.n, lbm_real);
    LZ_ALLOC(z.oux, z.nobs, lbm_real); LZ_ALLOC(z.ouy, z.nobs, lbm_real);
    LZ_ALLOC(z.prof_x, (z.nx > z.ny ? z.nx : z.ny), lbm_real);
    LZ_ALLOC(z.dx, z.nd, lbm_real); LZ_ALLOC(z.dy, z.nd, lbm_real); LZ_ALLOC(z.dr, z.nd, lbm_real);
    LZ_ALLOC(z.dvx, z.nd, lbm_real); LZ_ALLOC(z.dvy, z.nd, lbm_real); LZ_ALLOC(z.dom, z.nd, lbm_real);
    LZ_ALLOC(z.dfx, z.nd, lbm_real); LZ_ALLOC(z.dfy, z.nd, lbm_real); LZ_ALLOC(z.dtq, z.nd, lbm_real);
    LZ_ALLOC(z.amount, z.nd, lbm_real); LZ_ALLOC(z.excess, z.nd, lbm_real); LZ_ALLOC(z.active, z.nd, unsigned char);
    LZ_ALLOC(z.frac2, z.n, lbm_real); LZ_ALLOC(z.owner2, z.n, int); LZ_ALLOC(z.iowner, z.n, int);
    for (c = 0; c < z.n; ++c) z.iowner[c] = -1;
    {
        int mixed = fz_chance(in, 128);
        for (c = 0; c < z.n; ++c) {
            unsigned b = mixed ? fz_u8(in) : 0;
            static const unsigned char other[] = {LBM_SOLID, LBM_MOVING_WALL, LBM_POROUS, LBM_PARTIAL, 5, 255, LBM_SOLID};
            z.type[c] = (unsigned char)(b < 192 ? LBM_FLUID : other[b % 7]);
            z.sigma[c] = LBR(fz_chance(in, 240) ? 0.1 : fz_num(in, 0, 2));
            z.obstacle[c] = fz_chance(in, 200) ? -1 : fz_index(in, z.nobs);
        }
    }
    for (i = 0; i < z.nobs; ++i) { z.oux[i] = LBR(fz_num(in, -0.05, 0.05)); z.ouy[i] = LBR(fz_num(in, -0.05, 0.05)); }
    for (i = 0; i < (z.nx > z.ny ? z.nx : z.ny); ++i) z.prof_x[i] = LBR(fz_num(in, -0.05, 0.05));
    for (i = 0; i < z.nd; ++i) {
        z.dx[i] = LBR(fz_num(in, -1, z.nx + 1)); z.dy[i] = LBR(fz_num(in, -1, z.ny + 1));
        z.dr[i] = LBR(fz_num(in, 0, 3));
        z.dvx[i] = LBR(fz_num(in, -0.01, 0.01)); z.dvy[i] = LBR(fz_num(in, -0.01, 0.01));
        z.dom[i] = LBR(fz_num(in, -0.01, 0.01));
        z.amount[i] = LBR(fz_num(in, -0.01, 0.01));
        z.active[i] = (unsigned char)fz_pick(in, 2);
    }
#undef LZ_ALLOC
    flags = (int)fz_u8(in);
    z.g = lbm_default_grid();
    z.g.work = fz_work(in, lbm_work_bytes(z.nx, z.ny), &z.g.work_bytes, &z.raw);
    {
        int st = lbm_attach(&z.g, z.nx, z.ny, flags & 1 ? NULL : z.type);
        fz_note("lbm: %d x %d, %d disks, %d labels, flags %d; lbm_attach -> %d", z.nx, z.ny, z.nd, z.nobs, flags, st);
    }
    z.g.collision = fz_chance(in, 240) ? fz_pick(in, 2) : fz_int(in, -1, 3);
    z.g.tau = LBR(fz_num(in, 0.51, 2));
    z.g.magic = LBR(fz_chance(in, 200) ? 0.25 : fz_num(in, 0, 1));
    if (flags & 2) { z.g.force[0] = LBR(fz_num(in, -1e-3, 1e-3)); z.g.force[1] = LBR(fz_num(in, -1e-3, 1e-3)); }
    if (flags & 4) { z.g.u_wall[0] = LBR(fz_num(in, -0.05, 0.05)); z.g.rho_wall = LBR(fz_num(in, 0.5, 1.5)); }
    if (flags & 8) {
        lbmz_edge(in, &z.g.left, z.prof_x);
        lbmz_edge(in, &z.g.right, z.prof_x);
    } else if (flags & 16) {
        lbmz_edge(in, &z.g.bottom, z.prof_x);
        lbmz_edge(in, &z.g.top, z.prof_x);
    }
    if (flags & 32) z.g.sigma = z.sigma; else z.g.sigma_all = LBR(fz_num(in, 0, 2));
    if (flags & 64) {
        z.g.obstacle = z.obstacle;
        z.g.n_obstacles = z.nobs;
        if (fz_chance(in, 128)) { z.g.obstacle_ux = z.oux; z.g.obstacle_uy = z.ouy; }
    }
    z.d = lbm_default_disks();
    z.d.n = z.nd;
    z.d.x = z.dx; z.d.y = z.dy; z.d.r = z.dr;
    if (flags & 128) { z.d.vx = z.dvx; z.d.vy = z.dvy; z.d.omega = z.dom; }
    z.d.fx = z.dfx; z.d.fy = z.dfy; z.d.torque = z.dtq;
    z.cap = lbm_release_capacity(&z.g, &z.d, 1);
    z.cell = (long *)fz_alloc(z.cap + 4, sizeof(long));
    z.dm = (lbm_real *)fz_alloc(z.cap + 4, sizeof(lbm_real));
    z.hood_bytes = lbm_hood_bytes(&z.g, &z.d, 3);
    z.hood = (double *)fz_alloc(z.hood_bytes / sizeof(double) + 1, sizeof(double));
    z.hood_clean = 0;
    {
        int st = lbm_init_uniform(&z.g, 1, 0, 0);
        fz_note("lbm_init_uniform(1, 0, 0) -> %d", st);
    }

    for (ops = 0; ops < 32 && fz_more(in); ++ops) {
        fz_snap sn;
        int op = fz_pick(in, ext ? 18 : 14), st, fin0 = 1;
        long where = -7;
        memset(&sn, 0, sizeof sn);
        switch (op) {
        case 0:
            lbmz_keep(&sn, &z);
            st = lbm_check(&z.g, &where);
            fz_note("lbm_check -> %d at %ld", st, where);
            /* where: a cell, a profile entry or a label */
            FZ_ASSERT(st == LBM_OK ? where == -1 : where >= -1 && (where < (long)z.n || where < z.g.n_obstacles));
            FZ_SAME(&sn, "lbm_check", st);
            break;
        case 1: {
            double rho = fz_num(in, 0.5, 1.5), ux = fz_num(in, -0.1, 0.1), uy = fz_num(in, -0.1, 0.1);
            lbmz_keep(&sn, &z);
            st = lbm_init_uniform(&z.g, LBR(rho), LBR(ux), LBR(uy));
            fz_note("lbm_init_uniform(%.17g, %.17g, %.17g) -> %d", rho, ux, uy, st);
            if (st == LBM_OK) { lbmz_finite(&z, 0); fz_drop(&sn); }
            else FZ_SAME(&sn, "lbm_init_uniform", st);
            break;
        }
        case 2: {
            int nul = fz_pick(in, 4);
            for (c = 0; c < z.n; ++c) {
                z.rho[c] = LBR(fz_chance(in, 248) ? fz_num(in, 0.9, 1.1) : fz_num(in, -1, 1));
                z.ux[c] = LBR(fz_num(in, -0.05, 0.05));
                z.uy[c] = LBR(fz_num(in, -0.05, 0.05));
            }
            lbmz_keep(&sn, &z);
            st = lbm_init_equilibrium(&z.g, nul == 3 ? NULL : z.rho, nul == 1 ? NULL : z.ux, nul == 2 ? NULL : z.uy);
            fz_note("lbm_init_equilibrium -> %d", st);
            if (st == LBM_OK) { lbmz_finite(&z, 0); fz_drop(&sn); }
            else FZ_SAME(&sn, "lbm_init_equilibrium", st);
            break;
        }
        case 3: {
            unsigned char *ty = fz_chance(in, 8) ? NULL : z.type;
            lbmz_keep(&sn, &z);
            fz_keep(&sn, "g.disks", &z.g.disks, sizeof z.g.disks);
            fz_keep(&sn, "g.psm_frac", &z.g.psm_frac, sizeof z.g.psm_frac);
            st = lbm_psm_map(&z.g, &z.d, ty, z.frac, z.owner);
            fz_note("lbm_psm_map -> %d", st);
            if (st == LBM_OK) {
                if (!z.alt) lbmz_track_zero(&z); /* lbm_psm_update's block zeroed after a map (its doc) */
                for (c = 0; c < lbm_cells(z.g.nx, z.g.ny); ++c) { /* the grid's cells (it may be attached smaller) */
                    FZ_ASSERT(z.frac[c] >= 0 && z.frac[c] <= 1);
                    if (z.type[c] == LBM_PARTIAL) FZ_ASSERT(z.owner[c] >= 0 && z.owner[c] < z.d.n && z.frac[c] > 0);
                }
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "lbm_psm_map", st);
            break;
        }
        case 4:
        case 5: {
            int steps = op == 4 ? 1 : fz_int(in, 1, 50), k;
            for (k = 0; k < steps; ++k) {
                double fmax = lbmz_fmax(&z);
                int fin1 = lbmz_state_finite(&z);
                lbm_real *values;
                memset(&sn, 0, sizeof sn);
                lbmz_keep_step(&sn, &z, &values);
                st = lbm_step(&z.g);
                if (st != LBM_OK || fz_tracing) fz_note("lbm_step -> %d", st);
                if (st == LBM_OK) {
                    FZ_ASSERT(fin1); /* a non-finite population of a fluid-like cell is refused */
                    if (fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX)) lbmz_finite(&z, 1);
                    fz_drop(&sn);
                    free(values);
                } else {
                    lbmz_same_step(&sn, &z, values, __LINE__, "lbm_step", st);
                    free(values);
                    break;
                }
            }
            fz_note("lbm: %d of %d steps", k, steps);
            break;
        }
        case 6: {
            int k, m = fz_int(in, 0, 4);
            long cells[4];
            lbm_real dm[4];
            for (k = 0; k < m; ++k) {
                cells[k] = (long)fz_index(in, (int)z.n);
                dm[k] = LBR(fz_num(in, -0.1, 0.1));
            }
            fin0 = lbmz_state_finite(&z);
            lbmz_keep(&sn, &z);
            st = lbm_add_mass(&z.g, fz_chance(in, 8) ? -1 : m, cells, dm);
            fz_note("lbm_add_mass(%d) -> %d", m, st);
            if (st == LBM_OK) { if (fin0) lbmz_finite(&z, 0); fz_drop(&sn); }
            else FZ_SAME(&sn, "lbm_add_mass", st);
            break;
        }
        case 7: {
            double reach = fz_chance(in, 200) ? 1 : fz_num(in, 0, 3);
            size_t need = lbm_release_capacity(&z.g, &z.d, LBR(reach)), cap = z.cap + 4;
            if (need < cap && fz_chance(in, 224)) cap = need;
            else if (fz_chance(in, 128)) cap = need > 0 ? need - 1 : 0;
            if (cap > z.cap + 4) cap = z.cap + 4;
            fin0 = lbmz_state_finite(&z);
            if (fz_chance(in, 128)) { /* lbm_release_kept, against lbm_release while the record is clean */
                size_t hb = fz_chance(in, 240) ? z.hood_bytes : (size_t)fz_int(in, 0, 64);
                const void *hood = fz_chance(in, 16) ? NULL : z.hood;
                unsigned char *w0 = (unsigned char *)malloc(z.g.work_bytes + 1), *w1 = (unsigned char *)malloc(z.g.work_bytes + 1);
                double added0 = z.g.added, added1;
                lbm_grid g0 = z.g;
                int st2;
                int diff = z.hood_clean && z.g.work != NULL; /* against lbm_release on the same block */
                if (!w0 || !w1) abort();
                if (diff) memcpy(w0, z.g.work, z.g.work_bytes);
                lbmz_keep(&sn, &z);
                st = lbm_release_kept(&z.g, &z.d, LBR(reach), z.amount, z.cell, z.dm, cap, hood, hb);
                fz_note("lbm_release_kept(reach %.17g, cap %zu of %zu, record %zu bytes, clean %d) -> %d", reach, cap,
                        need, hb, z.hood_clean, st);
                if (st == LBM_OK) { if (fin0) lbmz_finite(&z, 0); fz_drop(&sn); }
                else FZ_SAME(&sn, "lbm_release_kept", st);
                if (diff) {
                    memcpy(w1, z.g.work, z.g.work_bytes);
                    added1 = z.g.added;
                    memcpy(z.g.work, w0, z.g.work_bytes);
                    z.g.added = added0;
                    z.g.store = g0.store;
                    st2 = lbm_release(&z.g, &z.d, LBR(reach), z.amount, z.cell, z.dm, cap);
                    FZ_ASSERT(st2 == st);
                    FZ_ASSERT(memcmp(w1, z.g.work, z.g.work_bytes) == 0 && memcmp(&added1, &z.g.added, sizeof added1) == 0);
                }
                free(w0);
                free(w1);
                break;
            }
            lbmz_keep(&sn, &z);
            st = lbm_release(&z.g, &z.d, LBR(reach), z.amount, z.cell, z.dm, cap);
            fz_note("lbm_release(reach %.17g, cap %zu of %zu) -> %d", reach, cap, need, st);
            if (st == LBM_OK) { if (fin0) lbmz_finite(&z, 0); fz_drop(&sn); }
            else FZ_SAME(&sn, "lbm_release", st);
            break;
        }
        case 8: {
            double reach = fz_chance(in, 200) ? 1 : fz_num(in, 0, 3), rho0 = fz_num(in, 0.9, 1.1);
            int keep_hood = fz_chance(in, 128);
            size_t hb = fz_chance(in, 240) ? z.hood_bytes : (size_t)fz_int(in, 0, 64);
            lbmz_keep(&sn, &z);
            if (keep_hood) { /* the record is the call's scratch: not compared */
                st = lbm_sample_keep(&z.g, &z.d, LBR(reach), LBR(rho0), fz_chance(in, 64) ? NULL : z.active, z.excess,
                                     fz_chance(in, 16) ? (void *)((unsigned char *)z.hood + 1) : (void *)z.hood, hb);
                z.hood_clean = st == LBM_OK;
            } else
                st = lbm_sample(&z.g, &z.d, LBR(reach), LBR(rho0), fz_chance(in, 64) ? NULL : z.active, z.excess);
            fz_note("lbm_sample%s(reach %.17g, rho0 %.17g) -> %d", keep_hood ? "_keep" : "", reach, rho0, st);
            /* a mean that is not finite: every excess 0; a refusal by the checks: nothing written */
            if (st == LBM_OK || (st == LBM_ERR_NON_FINITE && fz_region_changed(&sn, z.excess))) {
                fz_snap keep = sn;
                /* excess is the output: the rest must be as it was; finite, and every
                   excess 0 when a mean is not finite (documented) */
                int r;
                for (r = 0; r < keep.k; ++r)
                    if (keep.p[r] == (const void *)z.excess) keep.n[r] = 0;
                for (r = 0; r < z.nd && r < z.d.n; ++r)
                    FZ_ASSERT(fz_finite((double)z.excess[r]) && (st == LBM_OK || z.excess[r] == 0));
                FZ_SAME(&keep, "lbm_sample (only excess written)", st);
            } else
                FZ_SAME(&sn, "lbm_sample", st);
            break;
        }
        case 9: {
            long cell = fz_index(in, (int)z.n), to = fz_index(in, (int)z.n);
            double drop = fz_num(in, 0, 1.2);
            fin0 = lbmz_state_finite(&z);
            lbmz_keep(&sn, &z);
            st = lbm_cover_cell(&z.g, fz_chance(in, 8) ? NULL : z.type, cell, to, LBR(drop));
            fz_note("lbm_cover_cell(%ld, %ld, %.17g) -> %d", cell, to, drop, st);
            if (st == LBM_OK) { if (fin0) lbmz_finite(&z, 0); fz_drop(&sn); }
            else FZ_SAME(&sn, "lbm_cover_cell", st);
            break;
        }
        case 10: { /* read-backs: nothing of the grid changes */
            lbm_stats ls;
            lbm_real ofx[3], ofy[3], otq[3], opx[3] = {1, 2, 3}, opy[3] = {1, 2, 3};
            lbm_real *rho = (lbm_real *)fz_alloc(z.n, sizeof(lbm_real));
            lbm_units u;
            double a[5];
            lbmz_keep(&sn, &z);
            st = lbm_get_stats(&z.g, &ls);
            fz_note("lbm_get_stats -> %d", st);
            st = lbm_moments(&z.g, rho, z.ux, fz_chance(in, 64) ? NULL : z.uy);
            fz_note("lbm_moments -> %d", st);
            if (z.nobs > 0 && fz_chance(in, 128)) opx[fz_pick(in, z.nobs)] = LBR(fz_num(in, 0, 1));
            st = lbm_obstacle_forces(&z.g, ofx, ofy, fz_chance(in, 128) ? otq : NULL, fz_chance(in, 64) ? NULL : opx,
                                     fz_chance(in, 64) ? NULL : opy);
            fz_note("lbm_obstacle_forces -> %d", st);
            FZ_SAME(&sn, "an lbm read-back", st);
            for (i = 0; i < 5; ++i) a[i] = fz_num(in, 0, 2);
            memset(&u, 0x33, sizeof u);
            st = lbm_units_check(a[0], a[1], a[2], a[3], a[4], &u);
            fz_note("lbm_units_check -> %d", st);
            if (st == LBM_ERR_INVALID_ARGUMENT) {
                unsigned char junk[sizeof u];
                memset(junk, 0x33, sizeof junk);
                FZ_ASSERT(memcmp(junk, &u, sizeof u) == 0);
            }
            free(rho);
            break;
        }
        case 11: { /* the host changes something */
            int what = fz_pick(in, 22), k = z.nd ? fz_pick(in, z.nd) : 0;
            size_t cc = z.n ? (size_t)fz_pick(in, (int)(z.n < 256 ? z.n : 256)) : 0;
            z.hood_clean = 0; /* a write lbm_release_kept cannot tell (documented) */
            double v = fz_num(in, -0.1, 0.1);
            fz_note("lbm host change %d at %d/%zu: %.17g", what, k, cc, v);
            switch (what) {
            case 0: z.g.tau = LBR(0.5 + v); break;
            case 1: z.g.collision = fz_int(in, -1, 2); break;
            case 2: z.g.magic = LBR(v); break;
            case 3: z.g.force[fz_pick(in, 2)] = LBR(v); break;
            case 4: z.g.u_wall[fz_pick(in, 2)] = LBR(v); break;
            case 5: z.g.rho_wall = LBR(v + 1); break;
            case 6: z.type[cc] = (unsigned char)fz_u8(in); break;
            case 7:
                if (lbmz_attached(&z)) { /* the host writes one population */
                    lbm_real f[9];
                    int i = fz_pick(in, 9);
                    if (lbmz_pops(&z, cc, f)) { f[i] = LBR(fz_num(in, 0, 1)); lbm_set_populations(&z.g, (long)cc, f); }
                }
                break;
            case 8: if (z.nd) z.dx[k] = LBR(fz_num(in, 0, (double)z.nx)); break;
            case 9: if (z.nd) z.dr[k] = LBR(fz_num(in, 0, 3)); break;
            case 10: if (z.nd) z.dvx[k] = LBR(v); break;
            case 11: z.d.n = fz_int(in, -1, z.nd); break;
            case 12: z.g.disks = fz_chance(in, 128) ? &z.d : NULL; break;
            case 13: z.g.left.kind = fz_int(in, -1, 4); break;
            case 14: z.g.right.rho = LBR(fz_num(in, 0.9, 1.1)); break;
            case 15: z.g.top.kind = fz_int(in, -1, 4); break;
            case 16: z.g.left.ux = LBR(fz_num(in, -1, 1)); break;
            case 17: z.sigma[cc] = LBR(fz_num(in, 0, 2)); z.g.sigma_all = LBR(fz_num(in, 0, 2)); break;
            case 18: z.obstacle[cc] = fz_index(in, z.nobs); break;
            case 19: if (z.nd) z.amount[k] = LBR(fz_num(in, -1, 1)); break;
            case 20: z.g.n_obstacles = fz_int(in, -1, z.nobs); break;
            default:
                z.frac[cc] = LBR(fz_num(in, 0, 1));
                z.owner[cc] = fz_index(in, z.nd);
                if (!z.alt) lbmz_track_zero(&z); /* lbm_psm_update's block zeroed after frac / owner written */
                break;
            }
            break;
        }
        case 12: { /* attach again, with another work block (or a faulty one) */
            lbm_grid before = z.g;
            void *raw = NULL, *w;
            size_t bytes;
            w = fz_work(in, lbm_work_bytes(z.nx, z.ny), &bytes, &raw);
            z.g.work = w;
            z.g.work_bytes = bytes;
            st = lbm_attach(&z.g, z.nx, z.ny, z.g.type);
            fz_note("lbm_attach(%zu bytes at %p) -> %d", bytes, w, st);
            if (st != LBM_OK) {
                z.g.work = before.work;
                z.g.work_bytes = before.work_bytes;
                FZ_ASSERT(memcmp(&before, &z.g, sizeof before) == 0);
                free(raw);
            } else {
                free(z.raw);
                z.raw = raw;
                st = lbm_init_uniform(&z.g, 1, 0, 0);
                fz_note("lbm_init_uniform(1, 0, 0) -> %d", st);
            }
            break;
        }
        case 14: { /* the disks moved between lbm_psm_update calls; the host changing types between */
            int calls = fz_int(in, 1, 16), k;
            z.hood_clean = 0; /* the host's type writes: lbm_release_kept cannot tell (documented) */
            if (!z.traw) lbmz_track_new(&z, in);
            for (k = 0; k < calls && fz_more(in); ++k) {
                int h = fz_pick(in, 16);
                if (h < 12) lbmz_move(&z, in);
                else if (h == 12 && z.n) { /* the host writes a type */
                    static const unsigned char ty[] = {LBM_FLUID, LBM_SOLID, LBM_FLUID, LBM_SOLID, LBM_POROUS, LBM_PARTIAL, LBM_MOVING_WALL, 9};
                    size_t cc = (size_t)fz_pick(in, (int)(z.n < 256 ? z.n : 256));
                    z.type[cc] = ty[fz_pick(in, 8)];
                    fz_note("lbm host: type %d at %zu", z.type[cc], cc);
                } else if (h == 13 && z.n) { /* lbm_cover_cell */
                    long cell = (long)fz_pick(in, (int)(z.n < 256 ? z.n : 256)), to = (long)fz_pick(in, (int)(z.n < 256 ? z.n : 256));
                    fin0 = lbmz_state_finite(&z);
                    memset(&sn, 0, sizeof sn);
                    lbmz_keep(&sn, &z);
                    st = lbm_cover_cell(&z.g, z.type, cell, to, LBR(fz_num(in, 0, 1)));
                    fz_note("lbm_cover_cell(%ld, %ld) -> %d", cell, to, st);
                    if (st == LBM_OK) { if (fin0) lbmz_finite(&z, 0); fz_drop(&sn); }
                    else FZ_SAME(&sn, "lbm_cover_cell", st);
                }
                lbmz_update(&z, in);
            }
            break;
        }
        case 15: { /* the host changes what the update is used with, then calls it */
            int what = fz_pick(in, 10);
            if (!z.traw) lbmz_track_new(&z, in);
            switch (what) {
            case 0: lbmz_track_new(&z, in); break;
            case 1: z.alt = !z.alt; break; /* the other frac / owner arrays */
            case 2: z.g.psm_area = fz_chance(in, 248) ? !z.g.psm_area : fz_int(in, -1, 3); break;
            case 3: z.g.left.kind = z.g.right.kind = z.g.left.kind == LBM_EDGE_PERIODIC ? LBM_EDGE_PRESSURE : LBM_EDGE_PERIODIC; break;
            case 4: z.g.bottom.kind = z.g.top.kind = z.g.bottom.kind == LBM_EDGE_PERIODIC ? LBM_EDGE_PRESSURE : LBM_EDGE_PERIODIC; break;
            case 5: z.d.n = fz_chance(in, 240) ? fz_int(in, 0, z.nd) : -1; break;
            case 6: { /* attached again at a size the arrays hold (or back at their own) */
                int nx2 = fz_chance(in, 96) ? z.nx : fz_int(in, 1, z.nx), ny2 = fz_chance(in, 96) ? z.ny : fz_int(in, 1, z.ny);
                lbm_grid before = z.g;
                st = lbm_attach(&z.g, nx2, ny2, z.g.type);
                fz_note("lbm_attach(%d x %d of %d x %d) -> %d", nx2, ny2, z.nx, z.ny, st);
                if (st != LBM_OK) FZ_ASSERT(memcmp(&before, &z.g, sizeof before) == 0);
                else fz_note("lbm_init_uniform(1, 0, 0) -> %d", lbm_init_uniform(&z.g, 1, 0, 0));
                break;
            }
            case 7: lbmz_track_zero(&z); break;
            default: break;
            }
            fz_note("lbm psm host change %d: area %d, periodic %d %d, %d disks, %s", what, z.g.psm_area,
                    lbm__xperiodic(&z.g), lbm__yperiodic(&z.g), z.d.n, z.alt ? "frac2" : "frac");
            lbmz_update(&z, in);
            break;
        }
        case 16: lbmz_ibb(&z, in); break;
        case 17: { /* disks moving through the gas: lbm_ibb_map, a step, a move */
            int calls = fz_int(in, 1, 12), k;
            for (k = 0; k < calls && fz_more(in); ++k) {
                lbmz_ibb(&z, in);
                if (z.g.ibb == &z.ibb) {
                    double fmax = lbmz_fmax(&z);
                    int fin1 = lbmz_state_finite(&z);
                    lbm_real *values;
                    memset(&sn, 0, sizeof sn);
                    lbmz_keep_step(&sn, &z, &values);
                    st = lbm_step(&z.g);
                    fz_note("lbm_step (links) -> %d", st);
                    if (st == LBM_OK) {
                        FZ_ASSERT(fin1);
                        if (fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX)) lbmz_finite(&z, 1);
                        fz_drop(&sn);
                    } else
                        lbmz_same_step(&sn, &z, values, __LINE__, "lbm_step", st);
                    free(values);
                }
                lbmz_move(&z, in);
                if (fz_chance(in, 16)) z.g.ibb = NULL;
            }
            break;
        }
        default: { /* the normal path: map, release, step, sample */
            int steps = fz_int(in, 1, 30), k;
            st = lbm_psm_map(&z.g, &z.d, z.type, z.frac, z.owner);
            if (st == LBM_OK && !z.alt) lbmz_track_zero(&z);
            for (k = 0; st == LBM_OK && k < steps; ++k) {
                double fmax = lbmz_fmax(&z);
                lbm_real *values;
                memset(&sn, 0, sizeof sn);
                lbmz_keep(&sn, &z);
                st = lbm_release(&z.g, &z.d, 1, z.amount, z.cell, z.dm, z.cap);
                if (st != LBM_OK) { FZ_SAME(&sn, "lbm_release", st); break; }
                fz_drop(&sn);
                lbmz_keep_step(&sn, &z, &values);
                fin0 = lbmz_state_finite(&z);
                st = lbm_step(&z.g);
                if (st != LBM_OK) { lbmz_same_step(&sn, &z, values, __LINE__, "lbm_step", st); free(values); break; }
                free(values);
                FZ_ASSERT(fin0);
                if (fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX)) lbmz_finite(&z, 1);
                fz_drop(&sn);
            }
            fz_note("lbm run: %d of %d steps -> %d", k, steps, st);
            break;
        }
        }
    }
    free(z.type); free(z.frac); free(z.owner); free(z.sigma); free(z.obstacle); free(z.rho); free(z.ux); free(z.uy);
    free(z.oux); free(z.ouy); free(z.prof_x); free(z.dx); free(z.dy); free(z.dr); free(z.dvx); free(z.dvy);
    free(z.dom); free(z.dfx); free(z.dfy); free(z.dtq); free(z.amount); free(z.excess); free(z.active);
    free(z.cell); free(z.dm); free(z.raw); free(z.hood);
    free(z.frac2); free(z.owner2); free(z.iowner); free(z.traw);
    free(z.ibb.cell); free(z.ibb.dir); free(z.ibb.q); free(z.ibb.disk); free(z.ibb.save);
}

/* =====================================================================================
   3. coaldiff.h: Laguerre cells
   ===================================================================================== */

#define KZ_N 10
#define KZ_P 48

static void cells_run(fz_in *in) {
    int dim = fz_chance(in, 160) ? 2 : fz_chance(in, 240) ? 3 : fz_int(in, -1, 5);
    int n = fz_int(in, 0, KZ_N), np = 0, i, k, st, nplanes = fz_int(in, 0, 2), ops;
    int dd = dim == 3 ? 3 : 2;
    cd_real *x = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real)), *y = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real));
    cd_real *zz = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real)), *r = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real));
    int *pi = (int *)fz_alloc(KZ_P, sizeof(int)), *pj = (int *)fz_alloc(KZ_P, sizeof(int));
    double planes[2 * 4], rc, plane_c[6 + 2];
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    int bf_cap;
    cd_real *measure, *face, *h_i, *h_j, *fcen, *bf_face, *bf_h, *bf_cen, *g, *kenv, *cenv;
    int *bf_particle, *bf_plane;
    double L = fz_num(in, 1, 10);
    for (i = 0; i < n; ++i) {
        x[i] = CDR(fz_num(in, 0, L));
        y[i] = CDR(fz_num(in, 0, L));
        zz[i] = CDR(fz_num(in, 0, L));
        r[i] = CDR(fz_chance(in, 200) ? fz_num(in, 0, 0.3 * L) : fz_num(in, -1, 1));
    }
    for (k = 0; k < 8; ++k) planes[k] = fz_num(in, -1, 1) * (k % (dd + 1) == dd ? L : 1);
    for (k = 0; k < 8; ++k) plane_c[k] = fz_chance(in, 64) ? (double)NAN : fz_num(in, 0, 1);
    rc = fz_chance(in, 128) ? HUGE_VAL : fz_num(in, 0.1, 2) * L;
    /* candidate pairs: from cd_cells_pairs, or the input's own (duplicates, self pairs, out of range) */
    if (fz_chance(in, 200)) {
        size_t pb = cd_cells_pairs_work_bytes(n), bytes;
        void *raw, *w = fz_work(in, pb, &bytes, &raw);
        int cap = fz_chance(in, 224) ? KZ_P : fz_int(in, 0, 4), got = -5;
        double prc = rc < HUGE_VAL || fz_chance(in, 128) ? rc : fz_num(in, 0, 1);
        fz_snap sn;
        memset(&sn, 0, sizeof sn);
        fz_keep(&sn, "pi", pi, KZ_P * sizeof(int));
        fz_keep(&sn, "pj", pj, KZ_P * sizeof(int));
        st = cd_cells_pairs(dim, n, x, y, dim == 3 ? zz : (fz_chance(in, 16) ? NULL : zz), prc, cap, pi, pj, &got, w, bytes);
        fz_note("cd_cells_pairs(dim %d, n %d, rc %.17g, cap %d) -> %d, %d", dim, n, prc, cap, st, got);
        if (st == CD_OK) {
            FZ_ASSERT(got >= 0 && got <= cap);
            for (k = 0; k < got; ++k) FZ_ASSERT(pi[k] >= 0 && pi[k] < pj[k] && pj[k] < n);
            np = got;
            fz_drop(&sn);
        } else {
            if (st == CD_ERR_OUTPUT_CAPACITY) FZ_ASSERT(got > cap);
            else FZ_ASSERT(got == -5);
            FZ_SAME(&sn, "cd_cells_pairs", st);
        }
        free(raw);
    } else {
        np = fz_int(in, 0, 20);
        for (k = 0; k < np; ++k) { pi[k] = fz_index(in, n); pj[k] = fz_index(in, n); }
    }
    s.dim = dim; s.n = n; s.x = x; s.y = y; s.z = dim == 3 ? zz : NULL; s.r = fz_chance(in, 32) ? NULL : r;
    s.npairs = np; s.pi = pi; s.pj = pj; s.rc = rc;
    for (k = 0; k < 3; ++k) { s.lo[k] = fz_chance(in, 240) ? 0 : fz_num(in, -1, 1); s.hi[k] = fz_chance(in, 240) ? L : fz_num(in, 0, L); }
    s.nplanes = nplanes; s.planes = nplanes ? planes : NULL;
    if (fz_chance(in, 32)) s.max_vertices = fz_int(in, -1, 40);
    if (fz_chance(in, 32)) s.tol = fz_num(in, 0, 1e-6);
    bf_cap = fz_chance(in, 224) ? n * (2 * dd + nplanes) : fz_int(in, 0, 4);
    measure = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real));
    face = (cd_real *)fz_alloc((size_t)np, sizeof(cd_real));
    h_i = (cd_real *)fz_alloc((size_t)np, sizeof(cd_real));
    h_j = (cd_real *)fz_alloc((size_t)np, sizeof(cd_real));
    fcen = (cd_real *)fz_alloc((size_t)(dd * np), sizeof(cd_real));
    bf_particle = (int *)fz_alloc((size_t)bf_cap, sizeof(int));
    bf_plane = (int *)fz_alloc((size_t)bf_cap, sizeof(int));
    bf_face = (cd_real *)fz_alloc((size_t)bf_cap, sizeof(cd_real));
    bf_h = (cd_real *)fz_alloc((size_t)bf_cap, sizeof(cd_real));
    bf_cen = (cd_real *)fz_alloc((size_t)(dd * bf_cap), sizeof(cd_real));
    g = (cd_real *)fz_alloc((size_t)np, sizeof(cd_real));
    kenv = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real));
    cenv = (cd_real *)fz_alloc((size_t)n, sizeof(cd_real));
    o.measure = measure; o.face = face;
    if (fz_chance(in, 128)) { o.h_i = h_i; o.h_j = h_j; }
    if (fz_chance(in, 128) && dim == dd) o.face_centroid = fcen;
    o.bf_cap = bf_cap; o.bf_particle = bf_particle; o.bf_plane = bf_plane; o.bf_face = bf_face; o.bf_h = bf_h;
    if (fz_chance(in, 128) && dim == dd) o.bf_centroid = bf_cen;
    fz_note("cells: dim %d, n %d, pairs %d, planes %d, bf_cap %d, max_vertices %d, tol %g, rc %g, box %g %g %g .. %g %g %g",
            dim, n, np, nplanes, bf_cap, s.max_vertices, s.tol, s.rc, s.lo[0], s.lo[1], s.lo[2], s.hi[0], s.hi[1], s.hi[2]);
    for (i = 0; i < n && fz_tracing; ++i)
        fz_note("  particle %d: %.17g %.17g %.17g r %.17g", i, (double)x[i], (double)y[i], (double)zz[i], (double)r[i]);

    for (ops = 0; ops < 8 && fz_more(in); ++ops) {
        int op = fz_pick(in, 5);
        long where = -7;
        fz_snap sn;
        memset(&sn, 0, sizeof sn);
        if (op == 0) {
            size_t bytes;
            void *raw, *w = fz_work(in, cd_cells_work_bytes(&s, &o), &bytes, &raw);
            cd_cells_out before = o;
            fz_keep(&sn, "measure", measure, (size_t)n * sizeof(cd_real));
            fz_keep(&sn, "face", face, (size_t)np * sizeof(cd_real));
            fz_keep(&sn, "h_i", h_i, (size_t)np * sizeof(cd_real)); fz_keep(&sn, "h_j", h_j, (size_t)np * sizeof(cd_real));
            fz_keep(&sn, "face_centroid", fcen, (size_t)(dd * np) * sizeof(cd_real));
            fz_keep(&sn, "bf_particle", bf_particle, (size_t)bf_cap * sizeof(int));
            fz_keep(&sn, "bf_plane", bf_plane, (size_t)bf_cap * sizeof(int));
            fz_keep(&sn, "bf_face", bf_face, (size_t)bf_cap * sizeof(cd_real));
            fz_keep(&sn, "bf_h", bf_h, (size_t)bf_cap * sizeof(cd_real));
            fz_keep(&sn, "bf_centroid", bf_cen, (size_t)(dd * bf_cap) * sizeof(cd_real));
            st = cd_cells_compute(&s, &o, w, bytes, &where);
            fz_note("cd_cells_compute -> %d at %ld, %d boundary faces", st, where, o.n_bfaces);
            if (st == CD_OK) {
                FZ_ASSERT(o.n_bfaces >= 0 && o.n_bfaces <= bf_cap);
                for (i = 0; i < n; ++i) FZ_ASSERT(fz_finite((double)measure[i]) && measure[i] >= 0);
                for (k = 0; k < np; ++k) FZ_ASSERT(fz_finite((double)face[k]) && face[k] >= 0);
                for (k = 0; k < o.n_bfaces && fz_tracing; ++k)
                    fz_note("  boundary face %d: particle %d plane %d face %.17g h %.17g", k, bf_particle[k],
                            bf_plane[k], (double)bf_face[k], (double)bf_h[k]);
                for (k = 0; k < o.n_bfaces; ++k) {
                    FZ_ASSERT(bf_particle[k] >= 0 && bf_particle[k] < n && bf_plane[k] >= 0 &&
                              bf_plane[k] < 2 * dim + nplanes && bf_face[k] >= 0);
                    /* an infinite boundary face of a finite box (found in 3D: cross products overflow) */
                    FZ_ASSERT(fz_finite((double)bf_face[k]) && fz_finite((double)bf_h[k]));
                }
                FZ_ASSERT(fz_finite(o.stats.total_measure));
                fz_drop(&sn);
            } else {
                if (st == CD_ERR_OUTPUT_CAPACITY) before.n_bfaces = o.n_bfaces;
                FZ_ASSERT(memcmp(&before, &o, sizeof o) == 0);
                FZ_SAME(&sn, "cd_cells_compute", st);
            }
            free(raw);
        } else if (op == 1) {
            size_t bytes;
            void *raw, *w = fz_work(in, cd_cells_work_bytes(&s, NULL), &bytes, &raw);
            int cap = fz_int(in, 0, 12), nf = -4, ci = fz_index(in, n);
            double meas = -4;
            cd_cells_face *faces = (cd_cells_face *)fz_alloc((size_t)cap, sizeof(cd_cells_face));
            fz_keep(&sn, "faces", faces, (size_t)cap * sizeof(cd_cells_face));
            st = cd_cells_cell(&s, ci, faces, cap, &nf, &meas, w, bytes, &where);
            fz_note("cd_cells_cell(%d, cap %d) -> %d, %d faces, measure %g", ci, cap, st, nf, meas);
            if (st == CD_OK) {
                int fin = fz_finite(meas);
                for (k = 0; k < nf; ++k) fin = fin && fz_finite(faces[k].measure);
                FZ_ASSERT(nf >= 0 && nf <= cap && meas >= 0);
                for (k = 0; k < nf; ++k) FZ_ASSERT(faces[k].measure >= 0);
                FZ_ASSERT(fin); /* as cd_cells_compute, which refuses a cell that is not finite */
                fz_drop(&sn);
            } else {
                FZ_ASSERT(meas == -4);
                FZ_ASSERT(st == CD_ERR_OUTPUT_CAPACITY ? nf > cap : nf == -4);
                FZ_SAME(&sn, "cd_cells_cell", st);
            }
            free(faces);
            free(raw);
        } else if (op == 2) {
            double dm = fz_num(in, 0, 2);
            fz_keep(&sn, "g", g, (size_t)np * sizeof(cd_real));
            st = cd_cells_links(&s, &o, dm, g);
            fz_note("cd_cells_links(D_m %.17g) -> %d", dm, st);
            if (st == CD_OK) {
                for (k = 0; k < np; ++k) FZ_ASSERT(fz_finite((double)g[k]) && g[k] >= 0);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "cd_cells_links", st);
        } else if (op == 3) {
            double dm = fz_num(in, 0, 2);
            if (fz_chance(in, 64)) o.n_bfaces = fz_int(in, -1, bf_cap + 1);
            if (fz_chance(in, 32) && bf_cap) bf_plane[fz_pick(in, bf_cap)] = fz_int(in, -1, 9);
            fz_keep(&sn, "k_env", kenv, (size_t)n * sizeof(cd_real));
            fz_keep(&sn, "c_env", cenv, (size_t)n * sizeof(cd_real));
            st = cd_cells_boundary(&s, &o, dm, plane_c, kenv, cenv, &where);
            fz_note("cd_cells_boundary(D_m %.17g) -> %d at %ld", dm, st, where);
            for (k = 0; k < 2 * dd + nplanes && fz_tracing; ++k) fz_note("  plane_c[%d] = %.17g", k, plane_c[k]);
            for (i = 0; i < n && fz_tracing; ++i) fz_note("  k_env %.17g c_env %.17g", (double)kenv[i], (double)cenv[i]);
            if (st == CD_OK) {
                for (i = 0; i < n; ++i) {
                    FZ_ASSERT(fz_finite((double)kenv[i]) && kenv[i] >= 0);
                    FZ_ASSERT(fz_finite((double)cenv[i]));
                }
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "cd_cells_boundary", st);
        } else {
            double ki = -2, kj = -2, dm = fz_num(in, 0, 2);
            int kk = fz_index(in, np);
            st = cd_cells_opening(&s, &o, kk, dm, &ki, &kj);
            fz_note("cd_cells_opening(%d, D_m %.17g) -> %d: %.17g, %.17g", kk, dm, st, ki, kj);
            if (st == CD_OK) FZ_ASSERT(ki >= 0 && kj >= 0 && ki == ki && kj == kj);
            else FZ_ASSERT(ki == -2 && kj == -2);
        }
    }
    free(x); free(y); free(zz); free(r); free(pi); free(pj); free(measure); free(face); free(h_i); free(h_j);
    free(fcen); free(bf_particle); free(bf_plane); free(bf_face); free(bf_h); free(bf_cen); free(g); free(kenv);
    free(cenv);
}

/* =====================================================================================
   4. coaldiff.h: Crank's and Bessel's functions
   ===================================================================================== */

static void analytic_run(fz_in *in) {
    int ops;
    for (ops = 0; ops < 16 && fz_more(in); ++ops) {
        double a = fz_num(in, 0, 0.3), b = fz_num(in, 0, 1), c0 = fz_num(in, 0, 1), c1 = fz_num(in, 0, 1),
               c2 = fz_num(in, 0, 1), v;
        int nt = fz_chance(in, 224) ? fz_int(in, 0, 60) : fz_int(in, -5, 5) * 100000, op = fz_pick(in, 19);
        int nan_arg, any_nan = a != a || b != b;
        int fin_c = fz_finite(c0) && fz_finite(c1) && fz_finite(c2);
        switch (op) {
        case 0: v = cd_sheet_loss(a, b); nan_arg = a != a; break; /* tol NaN means 1e-16 */
        case 1: v = cd_sheet_loss_terms(a, nt); nan_arg = a != a; break;
        case 2: v = cd_sheet_loss_tail(a, nt); nan_arg = a != a; break;
        case 3: v = cd_sheet_loss_short(a, nt); nan_arg = a != a; break;
        case 4: v = cd_ierfc(a); nan_arg = a != a; break;
        case 5:
            if (!fin_c) return;
            v = cd_sheet_profile(b, a, c0, c1, c2, nt); nan_arg = any_nan; break;
        case 6: v = cd_cylinder_loss(a, b); nan_arg = a != a; break;
        case 7: v = cd_cylinder_loss_terms(a, nt); nan_arg = a != a; break;
        case 8: v = cd_cylinder_loss_tail(a, nt); nan_arg = a != a; break;
        case 9: v = cd_cylinder_loss_short(a, nt); nan_arg = a != a; break;
        case 10:
            if (!fin_c) return;
            v = cd_cylinder_profile(b, a, c0, c1, nt); nan_arg = any_nan; break;
        case 11: v = cd_bessel_j0(a * 100); nan_arg = a != a; break;
        case 12: v = cd_bessel_j1(a * 100); nan_arg = a != a; break;
        case 13: v = cd_bessel_j0_zero(nt); nan_arg = -1; break; /* any n: no NaN rule stated */
        /* the sphere: NaN for tau < 0 (and rho outside [0, 1]), else a number */
        case 14: v = cd_sphere_loss(a, b); nan_arg = a != a || a < 0; break;
        case 15: v = cd_sphere_loss_terms(a, nt); nan_arg = a != a || a < 0; break;
        case 16: v = cd_sphere_loss_short(a, nt); nan_arg = a != a || a < 0; break;
        case 17: v = cd_sphere_loss_short_tail(a, nt); nan_arg = a != a || a < 0; break;
        default:
            if (!fin_c) return;
            v = cd_sphere_profile(b, a, c0, c1, nt); nan_arg = a != a || a < 0 || b != b || b < 0 || b > 1; break;
        }
        fz_note("analytic %d(%.17g, %.17g, n %d; %g %g %g) = %.17g", op, a, b, nt, c0, c1, c2, v);
        /* also for concentrations near DBL_MAX (the profiles sum scaled) and tau = inf */
        if (nan_arg >= 0) FZ_ASSERT((v != v) == nan_arg);
    }
}

/* ---- entry ------------------------------------------------------------------------- */

/* =====================================================================================
   5. lbm.h: the gas in 3D (D3Q19)
   ===================================================================================== */

#define L3_S 4 /* spheres at most */

typedef struct lbm3z {
    int nx, ny, nz, ns;
    size_t n;
    unsigned char *type, *active;
    lbm_real *frac, *rho, *ux, *uy, *uz;
    int *owner;
    lbm_real *sx, *sy, *sz, *sr, *svx, *svy, *svz, *swx, *swy, *swz, *sfx, *sfy, *sfz, *stx, *sty, *stz;
    lbm_real *amount, *excess, *dm;
    long *cell;
    size_t cap;
    void *raw;
    lbm_grid3d g;
    lbm_spheres3d s;
} lbm3z;

static int lbm3z_attached(const lbm3z *z) {
    lbm_real f[19];
    return lbm_cells3d(z->g.nx, z->g.ny, z->g.nz) == z->n && lbm_populations3d(&z->g, 0, f) == LBM_OK;
}

static int lbm3z_fluidlike(const lbm3z *z, size_t c) {
    int t = z->g.type ? z->g.type[c] : LBM_FLUID;
    return t == LBM_FLUID || t == LBM_PARTIAL;
}

/* What a failed call must leave as it was: the populations as lbm_populations3d reads them
   (a step may bring the layout up to date first, which moves bytes but no value), the
   layout's parity, the budgets, the types and the map, the spheres' forces. */
static lbm_real *lbm3z_values(const lbm3z *z) {
    size_t c;
    lbm_real *f = (lbm_real *)calloc(z->n * 19 + 1, sizeof *f);
    if (!f) abort();
    if (lbm3z_attached(z))
        for (c = 0; c < z->n; ++c) lbm_populations3d(&z->g, (long)c, f + 19 * c);
    f[19 * z->n] = (lbm_real)z->g.store.odd;
    return f;
}
static void lbm3z_keep(fz_snap *sn, const lbm3z *z, lbm_real **values) {
    size_t ns = (size_t)z->ns * sizeof(lbm_real);
    fz_keep(sn, "added", &z->g.added, sizeof z->g.added);
    fz_keep(sn, "removed", &z->g.removed, sizeof z->g.removed);
    fz_keep(sn, "outflow", z->g.outflow, sizeof z->g.outflow);
    fz_keep(sn, "wall_force", z->g.wall_force, sizeof z->g.wall_force);
    fz_keep(sn, "steps", &z->g.steps, sizeof z->g.steps);
    fz_keep(sn, "type", z->type, z->n);
    fz_keep(sn, "frac", z->frac, z->n * sizeof(lbm_real));
    fz_keep(sn, "owner", z->owner, z->n * sizeof(int));
    fz_keep(sn, "sphere fx", z->sfx, ns); fz_keep(sn, "sphere fy", z->sfy, ns); fz_keep(sn, "sphere fz", z->sfz, ns);
    fz_keep(sn, "sphere tx", z->stx, ns); fz_keep(sn, "sphere ty", z->sty, ns); fz_keep(sn, "sphere tz", z->stz, ns);
    fz_keep(sn, "excess", z->excess, ns);
    *values = lbm3z_values(z);
}
static void lbm3z_same(fz_snap *sn, const lbm3z *z, lbm_real *values, int line, const char *call, int st) {
    lbm_real *now = lbm3z_values(z);
    if (memcmp(values, now, (z->n * 19 + 1) * sizeof *now) != 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s returned %d but changed the populations (as lbm_populations3d reads them)", call, st);
        fz_fail(line, msg);
    }
    free(now);
    free(values);
    fz_same(sn, line, call, st);
}
static void lbm3z_ok(fz_snap *sn, lbm_real *values) {
    free(values);
    fz_drop(sn);
}

/* every population of the fluid-like cells finite */
static int lbm3z_state_finite(const lbm3z *z) {
    size_t c;
    int i;
    if (!lbm3z_attached(z)) return 1;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[19];
        if (!lbm3z_fluidlike(z, c)) continue;
        lbm_populations3d(&z->g, (long)c, f);
        for (i = 0; i < 19; ++i)
            if (!fz_finite((double)f[i])) return 0;
    }
    return 1;
}
static double lbm3z_fmax(const lbm3z *z) {
    double m = 0;
    size_t c;
    int i;
    if (!lbm3z_attached(z)) return 0;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[19];
        lbm_populations3d(&z->g, (long)c, f);
        for (i = 0; i < 19; ++i) {
            double v = fabs((double)f[i]);
            if (!(v <= m)) m = v;
        }
    }
    return m;
}
/* lbm3z_fmax and lbm3z_state_finite from the populations lbm3z_values read (zeros when
   the grid is not attached: 0 and 1, as those give), so that a step reads them once */
static double lbm3z_fmax_of(const lbm3z *z, const lbm_real *values) {
    double m = 0;
    size_t k;
    for (k = 0; k < 19 * z->n; ++k) {
        double v = fabs((double)values[k]);
        if (!(v <= m)) m = v;
    }
    return m;
}
static int lbm3z_finite_of(const lbm3z *z, const lbm_real *values) {
    size_t c;
    int i;
    for (c = 0; c < z->n; ++c)
        if (lbm3z_fluidlike(z, c))
            for (i = 0; i < 19; ++i)
                if (!fz_finite((double)values[19 * c + i])) return 0;
    return 1;
}
/* after an OK call that writes populations: every fluid-like cell's and every budget finite */
static void lbm3z_finite(const lbm3z *z, int forces) {
    size_t c;
    int i;
    if (!lbm3z_attached(z)) return;
    for (c = 0; c < z->n; ++c) {
        lbm_real f[19];
        if (!lbm3z_fluidlike(z, c)) continue;
        lbm_populations3d(&z->g, (long)c, f);
        for (i = 0; i < 19; ++i)
            if (!fz_finite((double)f[i])) {
                fz_note("population %d of cell %zu is %g", i, c, (double)f[i]);
                FZ_ASSERT(fz_finite((double)f[i]));
            }
    }
    for (i = 0; i < 6; ++i) FZ_ASSERT(fz_finite(z->g.outflow[i]));
    for (i = 0; i < 3; ++i) FZ_ASSERT(fz_finite(z->g.wall_force[i]));
    FZ_ASSERT(fz_finite(z->g.added) && fz_finite(z->g.removed));
    if (forces && z->g.spheres)
        for (i = 0; i < z->g.spheres->n; ++i)
            FZ_ASSERT(fz_finite((double)z->sfx[i]) && fz_finite((double)z->sfy[i]) && fz_finite((double)z->sfz[i]) &&
                      fz_finite((double)z->stx[i]) && fz_finite((double)z->sty[i]) && fz_finite((double)z->stz[i]));
}

static void lbm3z_faces(fz_in *in, lbm_grid3d *g) {
    int a, k;
    for (a = 0; a < 3; ++a) {
        int kind = fz_chance(in, 240) ? fz_pick(in, 3) : fz_int(in, -1, 4);
        int other = fz_chance(in, 248) ? kind : fz_pick(in, 3);
        g->face[2 * a].kind = kind;
        g->face[2 * a + 1].kind = other;
        for (k = 0; k < 3; ++k) {
            g->face[2 * a].u[k] = LBR(fz_chance(in, 200) ? 0 : fz_num(in, -0.05, 0.05));
            g->face[2 * a + 1].u[k] = LBR(fz_chance(in, 200) ? 0 : fz_num(in, -0.05, 0.05));
        }
    }
}

static void lbm3z_free(lbm3z *z) {
    free(z->type); free(z->active); free(z->frac); free(z->rho); free(z->ux); free(z->uy); free(z->uz); free(z->owner);
    free(z->sx); free(z->sy); free(z->sz); free(z->sr); free(z->svx); free(z->svy); free(z->svz);
    free(z->swx); free(z->swy); free(z->swz); free(z->sfx); free(z->sfy); free(z->sfz);
    free(z->stx); free(z->sty); free(z->stz); free(z->amount); free(z->excess); free(z->dm); free(z->cell);
    free(z->raw);
}

static void lbm3z_run(fz_in *in) {
    lbm3z z;
    int i, ops, flags;
    size_t c;
    memset(&z, 0, sizeof z);
    z.nx = fz_int(in, 1, 6);
    z.ny = fz_int(in, 1, 6);
    z.nz = fz_int(in, 1, 6);
    z.n = (size_t)z.nx * (size_t)z.ny * (size_t)z.nz;
    z.ns = fz_int(in, 0, L3_S);
#define L3_ALLOC(p, cnt, T) (p) = (T *)fz_alloc((size_t)(cnt), sizeof(T))
    L3_ALLOC(z.type, z.n, unsigned char); L3_ALLOC(z.frac, z.n, lbm_real); L3_ALLOC(z.owner, z.n, int);
    L3_ALLOC(z.rho, z.n, lbm_real); L3_ALLOC(z.ux, z.n, lbm_real); L3_ALLOC(z.uy, z.n, lbm_real);
    L3_ALLOC(z.uz, z.n, lbm_real);
    L3_ALLOC(z.sx, z.ns, lbm_real); L3_ALLOC(z.sy, z.ns, lbm_real); L3_ALLOC(z.sz, z.ns, lbm_real);
    L3_ALLOC(z.sr, z.ns, lbm_real); L3_ALLOC(z.svx, z.ns, lbm_real); L3_ALLOC(z.svy, z.ns, lbm_real);
    L3_ALLOC(z.svz, z.ns, lbm_real); L3_ALLOC(z.swx, z.ns, lbm_real); L3_ALLOC(z.swy, z.ns, lbm_real);
    L3_ALLOC(z.swz, z.ns, lbm_real); L3_ALLOC(z.sfx, z.ns, lbm_real); L3_ALLOC(z.sfy, z.ns, lbm_real);
    L3_ALLOC(z.sfz, z.ns, lbm_real); L3_ALLOC(z.stx, z.ns, lbm_real); L3_ALLOC(z.sty, z.ns, lbm_real);
    L3_ALLOC(z.stz, z.ns, lbm_real); L3_ALLOC(z.amount, z.ns, lbm_real); L3_ALLOC(z.excess, z.ns, lbm_real);
    L3_ALLOC(z.active, z.ns, unsigned char);
#undef L3_ALLOC
    {
        int mixed = fz_chance(in, 128);
        for (c = 0; c < z.n; ++c) {
            unsigned b = mixed ? fz_u8(in) : 0;
            static const unsigned char other[] = {LBM_SOLID, LBM_MOVING_WALL, LBM_POROUS, LBM_PARTIAL, 5, 255, LBM_SOLID};
            z.type[c] = (unsigned char)(b < 192 ? LBM_FLUID : other[b % 7]);
        }
    }
    for (i = 0; i < z.ns; ++i) {
        z.sx[i] = LBR(fz_num(in, -1, z.nx + 1)); z.sy[i] = LBR(fz_num(in, -1, z.ny + 1));
        z.sz[i] = LBR(fz_num(in, -1, z.nz + 1)); z.sr[i] = LBR(fz_num(in, 0, 3));
        z.svx[i] = LBR(fz_num(in, -0.01, 0.01)); z.svy[i] = LBR(fz_num(in, -0.01, 0.01));
        z.svz[i] = LBR(fz_num(in, -0.01, 0.01)); z.swx[i] = LBR(fz_num(in, -0.01, 0.01));
        z.swy[i] = LBR(fz_num(in, -0.01, 0.01)); z.swz[i] = LBR(fz_num(in, -0.01, 0.01));
        z.amount[i] = LBR(fz_num(in, -0.01, 0.01));
        z.active[i] = (unsigned char)fz_pick(in, 2);
    }
    flags = (int)fz_u8(in);
    z.g = lbm_default_grid3d();
    z.g.work = fz_work(in, lbm_work_bytes3d(z.nx, z.ny, z.nz), &z.g.work_bytes, &z.raw);
    if (flags & 8) lbm3z_faces(in, &z.g);
    {
        int st = lbm_attach3d(&z.g, z.nx, z.ny, z.nz, flags & 1 ? NULL : z.type);
        fz_note("lbm3d: %d x %d x %d, %d spheres, flags %d; lbm_attach3d -> %d", z.nx, z.ny, z.nz, z.ns, flags, st);
    }
    z.g.collision = fz_chance(in, 240) ? fz_pick(in, 2) : fz_int(in, -1, 3);
    z.g.tau = LBR(fz_num(in, 0.51, 2));
    z.g.magic = LBR(fz_chance(in, 200) ? 0.25 : fz_num(in, 0, 1));
    z.g.psm_weight = fz_chance(in, 240) ? fz_pick(in, 2) : fz_int(in, -1, 3);
    if (flags & 2)
        for (i = 0; i < 3; ++i) z.g.force[i] = LBR(fz_num(in, -1e-3, 1e-3));
    if (flags & 4) z.g.rho_wall = LBR(fz_num(in, 0.5, 1.5));
    z.s = lbm_default_spheres3d();
    z.s.n = z.ns;
    z.s.x = z.sx; z.s.y = z.sy; z.s.z = z.sz; z.s.r = z.sr;
    if (flags & 16) { z.s.vx = z.svx; z.s.vy = z.svy; z.s.vz = z.svz; }
    if (flags & 32) { z.s.wx = z.swx; z.s.wy = z.swy; z.s.wz = z.swz; }
    z.s.fx = z.sfx; z.s.fy = z.sfy; z.s.fz = z.sfz;
    z.s.tx = z.stx; z.s.ty = z.sty; z.s.tz = z.stz;
    z.cap = lbm_release_capacity3d(&z.g, &z.s, 1);
    if (z.cap > 100000) z.cap = 100000;
    z.cell = (long *)fz_alloc(z.cap + 4, sizeof(long));
    z.dm = (lbm_real *)fz_alloc(z.cap + 4, sizeof(lbm_real));
    {
        int st = lbm_init_uniform3d(&z.g, 1, 0, 0, 0);
        fz_note("lbm_init_uniform3d(1, 0, 0, 0) -> %d", st);
    }

    for (ops = 0; ops < 32 && fz_more(in); ++ops) {
        fz_snap sn;
        lbm_real *values;
        int op = fz_pick(in, 13), st, fin0;
        long where = -7;
        memset(&sn, 0, sizeof sn);
        switch (op) {
        case 0:
            lbm3z_keep(&sn, &z, &values);
            st = lbm_check3d(&z.g, &where);
            fz_note("lbm_check3d -> %d at %ld", st, where);
            FZ_ASSERT(st == LBM_OK ? where == -1 : where >= -1 && where < (long)z.n);
            lbm3z_same(&sn, &z, values, __LINE__, "lbm_check3d", st);
            break;
        case 1: {
            double rho = fz_num(in, 0.5, 1.5), ux = fz_num(in, -0.1, 0.1), uy = fz_num(in, -0.1, 0.1),
                   uz = fz_num(in, -0.1, 0.1);
            lbm3z_keep(&sn, &z, &values);
            st = lbm_init_uniform3d(&z.g, LBR(rho), LBR(ux), LBR(uy), LBR(uz));
            fz_note("lbm_init_uniform3d(%.17g, %.17g, %.17g, %.17g) -> %d", rho, ux, uy, uz, st);
            if (st == LBM_OK) { lbm3z_finite(&z, 0); lbm3z_ok(&sn, values); }
            else lbm3z_same(&sn, &z, values, __LINE__, "lbm_init_uniform3d", st);
            break;
        }
        case 2: {
            int nul = fz_pick(in, 5);
            for (c = 0; c < z.n; ++c) {
                z.rho[c] = LBR(fz_chance(in, 248) ? fz_num(in, 0.9, 1.1) : fz_num(in, -1, 1));
                z.ux[c] = LBR(fz_num(in, -0.05, 0.05));
                z.uy[c] = LBR(fz_num(in, -0.05, 0.05));
                z.uz[c] = LBR(fz_num(in, -0.05, 0.05));
            }
            lbm3z_keep(&sn, &z, &values);
            st = lbm_init_equilibrium3d(&z.g, nul == 4 ? NULL : z.rho, nul == 1 ? NULL : z.ux, nul == 2 ? NULL : z.uy,
                                        nul == 3 ? NULL : z.uz);
            fz_note("lbm_init_equilibrium3d -> %d", st);
            if (st == LBM_OK) { lbm3z_finite(&z, 0); lbm3z_ok(&sn, values); }
            else lbm3z_same(&sn, &z, values, __LINE__, "lbm_init_equilibrium3d", st);
            break;
        }
        case 3: {
            unsigned char *ty = fz_chance(in, 8) ? NULL : z.type;
            lbm3z_keep(&sn, &z, &values);
            fz_keep(&sn, "g.spheres", &z.g.spheres, sizeof z.g.spheres);
            fz_keep(&sn, "g.psm_frac", &z.g.psm_frac, sizeof z.g.psm_frac);
            fz_keep(&sn, "g.type", &z.g.type, sizeof z.g.type);
            st = lbm_psm_map3d(&z.g, &z.s, ty, z.frac, z.owner);
            fz_note("lbm_psm_map3d -> %d", st);
            if (st == LBM_OK) {
                for (c = 0; c < z.n; ++c) {
                    FZ_ASSERT(z.frac[c] >= 0 && z.frac[c] <= 1);
                    if (z.type[c] == LBM_PARTIAL) FZ_ASSERT(z.owner[c] >= 0 && z.owner[c] < z.s.n && z.frac[c] > 0);
                }
                lbm3z_ok(&sn, values);
            } else
                lbm3z_same(&sn, &z, values, __LINE__, "lbm_psm_map3d", st);
            break;
        }
        case 4:
        case 5: {
            int steps = op == 4 ? 1 : fz_int(in, 1, 30), k;
            for (k = 0; k < steps; ++k) {
                double fmax;
                int fin1;
                memset(&sn, 0, sizeof sn);
                lbm3z_keep(&sn, &z, &values);
                fmax = lbm3z_fmax_of(&z, values);
                fin1 = lbm3z_finite_of(&z, values);
                st = lbm_step3d(&z.g);
                if (st != LBM_OK || fz_tracing) fz_note("lbm_step3d -> %d", st);
                if (st == LBM_OK) {
                    FZ_ASSERT(fin1); /* a non-finite population of a fluid-like cell is refused */
                    if (fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX)) lbm3z_finite(&z, 1);
                    lbm3z_ok(&sn, values);
                } else {
                    lbm3z_same(&sn, &z, values, __LINE__, "lbm_step3d", st);
                    break;
                }
            }
            fz_note("lbm3d: %d of %d steps", k, steps);
            break;
        }
        case 6: {
            int k, m = fz_int(in, 0, 4);
            long cells[4];
            lbm_real dm[4];
            for (k = 0; k < m; ++k) {
                cells[k] = (long)fz_index(in, (int)z.n);
                dm[k] = LBR(fz_num(in, -0.1, 0.1));
            }
            fin0 = lbm3z_state_finite(&z);
            lbm3z_keep(&sn, &z, &values);
            st = lbm_add_mass3d(&z.g, fz_chance(in, 8) ? -1 : m, cells, dm);
            fz_note("lbm_add_mass3d(%d) -> %d", m, st);
            if (st == LBM_OK) { if (fin0) lbm3z_finite(&z, 0); lbm3z_ok(&sn, values); }
            else lbm3z_same(&sn, &z, values, __LINE__, "lbm_add_mass3d", st);
            break;
        }
        case 7: {
            double reach = fz_chance(in, 200) ? 1 : fz_num(in, 0, 3);
            size_t need = lbm_release_capacity3d(&z.g, &z.s, LBR(reach)), cap = z.cap + 4;
            if (need < cap && fz_chance(in, 224)) cap = need;
            else if (fz_chance(in, 128)) cap = need > 0 ? need - 1 : 0;
            if (cap > z.cap + 4) cap = z.cap + 4;
            fin0 = lbm3z_state_finite(&z);
            lbm3z_keep(&sn, &z, &values);
            st = lbm_release3d(&z.g, &z.s, LBR(reach), z.amount, z.cell, z.dm, cap);
            fz_note("lbm_release3d(reach %.17g, cap %zu of %zu) -> %d", reach, cap, need, st);
            if (st == LBM_OK) { if (fin0) lbm3z_finite(&z, 0); lbm3z_ok(&sn, values); }
            else lbm3z_same(&sn, &z, values, __LINE__, "lbm_release3d", st);
            break;
        }
        case 8: {
            double reach = fz_chance(in, 200) ? 1 : fz_num(in, 0, 3), rho0 = fz_num(in, 0.9, 1.1);
            lbm3z_keep(&sn, &z, &values);
            st = lbm_sample3d(&z.g, &z.s, LBR(reach), LBR(rho0), fz_chance(in, 64) ? NULL : z.active, z.excess);
            fz_note("lbm_sample3d(reach %.17g, rho0 %.17g) -> %d", reach, rho0, st);
            /* a mean that is not finite: every excess 0; a refusal by the checks: nothing written */
            if (st == LBM_OK || (st == LBM_ERR_NON_FINITE && fz_region_changed(&sn, z.excess))) {
                int r;
                for (r = 0; r < sn.k; ++r) /* excess is the output: the rest must be as it was */
                    if (sn.p[r] == (const void *)z.excess) sn.n[r] = 0;
                for (i = 0; i < z.ns && i < z.s.n; ++i) FZ_ASSERT(fz_finite((double)z.excess[i]));
                if (st != LBM_OK) /* documented: every excess 0 when a mean is not finite */
                    for (i = 0; i < z.ns && i < z.s.n; ++i) FZ_ASSERT(z.excess[i] == 0);
            }
            lbm3z_same(&sn, &z, values, __LINE__, "lbm_sample3d", st);
            break;
        }
        case 9: {
            long cell = fz_index(in, (int)z.n), to = fz_index(in, (int)z.n);
            double drop = fz_num(in, 0, 1.2);
            fin0 = lbm3z_state_finite(&z);
            lbm3z_keep(&sn, &z, &values);
            st = lbm_cover_cell3d(&z.g, fz_chance(in, 8) ? NULL : z.type, cell, to, LBR(drop));
            fz_note("lbm_cover_cell3d(%ld, %ld, %.17g) -> %d", cell, to, drop, st);
            if (st == LBM_OK) { if (fin0) lbm3z_finite(&z, 0); lbm3z_ok(&sn, values); }
            else lbm3z_same(&sn, &z, values, __LINE__, "lbm_cover_cell3d", st);
            break;
        }
        case 10: { /* read-backs: nothing of the grid changes */
            lbm_stats ls;
            lbm_real f[19];
            lbm_real *rho = (lbm_real *)fz_alloc(z.n, sizeof(lbm_real));
            lbm3z_keep(&sn, &z, &values);
            st = lbm_get_stats3d(&z.g, &ls);
            fz_note("lbm_get_stats3d -> %d", st);
            if (st == LBM_OK && lbm3z_state_finite(&z)) FZ_ASSERT(fz_finite(ls.mass) || !(lbm3z_fmax(&z) < 1e300));
            st = lbm_moments3d(&z.g, rho, fz_chance(in, 64) ? NULL : z.ux, z.uy, fz_chance(in, 64) ? NULL : z.uz);
            fz_note("lbm_moments3d -> %d", st);
            st = lbm_populations3d(&z.g, fz_index(in, (int)z.n), fz_chance(in, 16) ? NULL : f);
            fz_note("lbm_populations3d -> %d", st);
            lbm3z_same(&sn, &z, values, __LINE__, "an lbm 3D read-back", st);
            free(rho);
            break;
        }
        case 11: { /* the host changes something */
            int what = fz_pick(in, 16), k = z.ns ? fz_pick(in, z.ns) : 0;
            size_t cc = z.n ? (size_t)fz_pick(in, (int)(z.n < 256 ? z.n : 256)) : 0;
            double v = fz_num(in, -0.1, 0.1);
            fz_note("lbm3d host change %d at %d/%zu: %.17g", what, k, cc, v);
            switch (what) {
            case 0: z.g.tau = LBR(0.5 + v); break;
            case 1: z.g.collision = fz_int(in, -1, 2); break;
            case 2: z.g.magic = LBR(v); break;
            case 3: z.g.force[fz_pick(in, 3)] = LBR(v); break;
            case 4: z.g.face[fz_pick(in, 6)].u[fz_pick(in, 3)] = LBR(v); break;
            case 5: z.g.rho_wall = LBR(v + 1); break;
            case 6: z.type[cc] = (unsigned char)fz_u8(in); break;
            case 7:
                if (lbm3z_attached(&z)) { /* the host writes one population */
                    lbm_real f[19];
                    lbm_populations3d(&z.g, (long)cc, f);
                    f[fz_pick(in, 19)] = LBR(fz_num(in, 0, 1));
                    lbm_set_populations3d(&z.g, (long)cc, f);
                }
                break;
            case 8: if (z.ns) z.sx[k] = LBR(fz_num(in, 0, (double)z.nx)); break;
            case 9: if (z.ns) z.sr[k] = LBR(fz_num(in, 0, 3)); break;
            case 10: if (z.ns) z.svz[k] = LBR(v); break;
            case 11: z.s.n = fz_int(in, -1, z.ns); break;
            case 12: z.g.spheres = fz_chance(in, 128) ? &z.s : NULL; break;
            case 13: { int f = fz_pick(in, 6); z.g.face[f].kind = fz_int(in, -1, 3); break; }
            case 14: z.g.psm_weight = fz_int(in, -1, 2); break;
            default: if (z.ns) z.amount[k] = LBR(fz_num(in, -1, 1)); break;
            }
            break;
        }
        default: { /* the normal path: map, release, step, sample */
            int steps = fz_int(in, 1, 20), k;
            st = lbm_psm_map3d(&z.g, &z.s, z.type, z.frac, z.owner);
            for (k = 0; st == LBM_OK && k < steps; ++k) {
                double fmax = lbm3z_fmax(&z);
                memset(&sn, 0, sizeof sn);
                lbm3z_keep(&sn, &z, &values);
                st = lbm_release3d(&z.g, &z.s, 1, z.amount, z.cell, z.dm, z.cap);
                if (st != LBM_OK) { lbm3z_same(&sn, &z, values, __LINE__, "lbm_release3d", st); break; }
                lbm3z_ok(&sn, values);
                lbm3z_keep(&sn, &z, &values);
                fin0 = lbm3z_finite_of(&z, values);
                st = lbm_step3d(&z.g);
                if (st != LBM_OK) { lbm3z_same(&sn, &z, values, __LINE__, "lbm_step3d", st); break; }
                FZ_ASSERT(fin0);
                if (fmax < 0.01 * (sizeof(lbm_real) < sizeof(double) ? FLT_MAX : DBL_MAX)) lbm3z_finite(&z, 1);
                lbm3z_ok(&sn, values);
            }
            fz_note("lbm3d run: %d of %d steps -> %d", k, steps, st);
            break;
        }
        }
    }
    lbm3z_free(&z);
}

/* =====================================================================================
   6. dem.h: spheres in 3D
   ===================================================================================== */

#define D3_N 12
#define D3_B 40

typedef struct dem3z {
    int n, nb, nw, cap, bcap;
    dem_real *x, *y, *z, *vx, *vy, *vz, *qw, *qx, *qy, *qz, *wx, *wy, *wz, *fx, *fy, *fz, *tx, *ty, *tz;
    dem_real *rad, *mass, *inert, *fxe, *fye, *fze, *txe, *tye, *tze;
    unsigned char *flag;
    int *bi, *bj, *blist;
    dem_real *rest, *frame, *strength;
    unsigned char *broken;
    dem_real *px, *py, *pz, *nx, *ny, *nz, *wvx, *wvy, *wvz, *wmass, *wfex, *wfey, *wfez, *wfx, *wfy, *wfz;
    unsigned char *wmode;
    int *ci, *cj, *cb;
    dem_real *cux, *cuy, *cuz;
    void *raw;
    dem_system3d s;
} dem3z;

static void dem3z_work(dem3z *z, fz_in *in) {
    free(z->raw);
    z->s.work = fz_work(in, dem_work_bytes3d(&z->s), &z->s.work_bytes, &z->raw);
}

/* the caller's arrays and the counters a failed call must leave alone */
static void dem3z_keep(fz_snap *sn, const dem3z *z) {
    size_t n = (size_t)z->n * sizeof(dem_real), nb = (size_t)z->nb, nw = (size_t)z->nw * sizeof(dem_real);
    size_t cap = (size_t)z->cap;
    fz_keep(sn, "x", z->x, n); fz_keep(sn, "y", z->y, n); fz_keep(sn, "z", z->z, n);
    fz_keep(sn, "vx", z->vx, n); fz_keep(sn, "vy", z->vy, n); fz_keep(sn, "vz", z->vz, n);
    fz_keep(sn, "qw", z->qw, n); fz_keep(sn, "qx", z->qx, n); fz_keep(sn, "qy", z->qy, n); fz_keep(sn, "qz", z->qz, n);
    fz_keep(sn, "wx", z->wx, n); fz_keep(sn, "wy", z->wy, n); fz_keep(sn, "wz", z->wz, n);
    fz_keep(sn, "fx", z->fx, n); fz_keep(sn, "fy", z->fy, n); fz_keep(sn, "fz", z->fz, n);
    fz_keep(sn, "tx", z->tx, n); fz_keep(sn, "ty", z->ty, n); fz_keep(sn, "tz", z->tz, n);
    fz_keep(sn, "radius", z->rad, n); fz_keep(sn, "mass", z->mass, n); fz_keep(sn, "inertia", z->inert, n);
    fz_keep(sn, "bond i", z->bi, nb * sizeof(int)); fz_keep(sn, "bond j", z->bj, nb * sizeof(int));
    fz_keep(sn, "rest", z->rest, nb * sizeof(dem_real));
    fz_keep(sn, "frame", z->frame, nb * DEM_BOND_FRAME3D * sizeof(dem_real));
    fz_keep(sn, "broken", z->broken, nb);
    fz_keep(sn, "wall px", z->px, nw); fz_keep(sn, "wall py", z->py, nw); fz_keep(sn, "wall pz", z->pz, nw);
    fz_keep(sn, "wall vx", z->wvx, nw); fz_keep(sn, "wall vy", z->wvy, nw); fz_keep(sn, "wall vz", z->wvz, nw);
    fz_keep(sn, "wall fx", z->wfx, nw); fz_keep(sn, "wall fy", z->wfy, nw); fz_keep(sn, "wall fz", z->wfz, nw);
    fz_keep(sn, "contact i", z->ci, cap * sizeof(int)); fz_keep(sn, "contact j", z->cj, cap * sizeof(int));
    fz_keep(sn, "contact bond", z->cb, cap * sizeof(int));
    fz_keep(sn, "contact utx", z->cux, cap * sizeof(dem_real)); fz_keep(sn, "contact uty", z->cuy, cap * sizeof(dem_real));
    fz_keep(sn, "contact utz", z->cuz, cap * sizeof(dem_real));
    fz_keep(sn, "c.n", &z->s.c.n, sizeof z->s.c.n);
    fz_keep(sn, "t", &z->s.t, sizeof z->s.t);
    fz_keep(sn, "n_broken_total", &z->s.n_broken_total, sizeof z->s.n_broken_total);
    fz_keep(sn, "rebuilds", &z->s.rebuilds, sizeof z->s.rebuilds);
}

static void dem3z_finite(const dem3z *z) {
    int i, k;
    for (i = 0; i < z->s.p.n; ++i) {
        FZ_ASSERT(fz_finite((double)z->x[i]) && fz_finite((double)z->y[i]) && fz_finite((double)z->z[i]));
        FZ_ASSERT(fz_finite((double)z->vx[i]) && fz_finite((double)z->vy[i]) && fz_finite((double)z->vz[i]));
        FZ_ASSERT(fz_finite((double)z->qw[i]) && fz_finite((double)z->qx[i]) && fz_finite((double)z->qy[i]) &&
                  fz_finite((double)z->qz[i]));
        FZ_ASSERT(fz_finite((double)z->wx[i]) && fz_finite((double)z->wy[i]) && fz_finite((double)z->wz[i]));
        FZ_ASSERT(fz_finite((double)z->fx[i]) && fz_finite((double)z->fy[i]) && fz_finite((double)z->fz[i]));
        FZ_ASSERT(fz_finite((double)z->tx[i]) && fz_finite((double)z->ty[i]) && fz_finite((double)z->tz[i]));
    }
    for (k = 0; k < z->s.w.n; ++k) {
        FZ_ASSERT(fz_finite((double)z->px[k]) && fz_finite((double)z->py[k]) && fz_finite((double)z->pz[k]));
        FZ_ASSERT(fz_finite((double)z->wvx[k]) && fz_finite((double)z->wvy[k]) && fz_finite((double)z->wvz[k]));
        FZ_ASSERT(fz_finite((double)z->wfx[k]) && fz_finite((double)z->wfy[k]) && fz_finite((double)z->wfz[k]));
    }
    FZ_ASSERT(z->s.c.n >= 0 && z->s.c.n <= z->s.c.cap);
    for (k = 0; k < z->s.c.n; ++k)
        FZ_ASSERT(fz_finite((double)z->cux[k]) && fz_finite((double)z->cuy[k]) && fz_finite((double)z->cuz[k]));
}

static double dem3z_dt(fz_in *in, const dem3z *z) {
    static const double f[] = {0.1, 0.15, 0.2, 0.5, 1, 1.001, 2, 10, 0};
    double dc = 0;
    unsigned b = fz_u8(in);
    if (b < 224 && dem_critical_dt3d(&z->s, &dc) == DEM_OK && fz_finite(dc)) return f[b % (sizeof f / sizeof f[0])] * dc;
    return fz_num(in, 1e-4, 0.1);
}

/* one dem_step3d, checked as demz_step checks dem_step */
static int dem3z_step(dem3z *z, double dt) {
    fz_snap sn;
    double t0 = z->s.t, t1 = t0 + dt;
    unsigned char *was = (unsigned char *)fz_alloc((size_t)z->nb, 1);
    int st, k, taken;
    const char *what;
    memset(&sn, 0, sizeof sn);
    memcpy(was, z->broken, (size_t)z->nb);
    dem3z_keep(&sn, z);
    st = dem_step3d(&z->s, dt);
    what = fz_changed(&sn);
    taken = z->s.t != t0 || (what && (st == DEM_ERR_NON_FINITE || st == DEM_ERR_BLOW_UP || st == DEM_ERR_CAPACITY ||
                                      st == DEM_ERR_BAD_BOND || st == DEM_ERR_NOT_PREPARED));
    if (st != DEM_OK || fz_tracing) fz_note("dem_step3d(%.17g) -> %d%s", dt, st, taken ? " (taken)" : "");
    if (st == DEM_OK || taken) {
        FZ_ASSERT(memcmp(&z->s.t, &t1, sizeof t1) == 0);
        for (k = 0; k < z->nb; ++k) FZ_ASSERT(z->broken[k] >= was[k]); /* never set back */
        if (st == DEM_OK) dem3z_finite(z);
        if (st == DEM_ERR_CAPACITY) FZ_ASSERT(z->s.n_broken > z->s.broken_cap);
        if (st != DEM_OK)
            FZ_ASSERT(st == DEM_ERR_NON_FINITE || st == DEM_ERR_BLOW_UP || st == DEM_ERR_CAPACITY ||
                      st == DEM_ERR_BAD_BOND || st == DEM_ERR_NOT_PREPARED);
        fz_drop(&sn);
    } else
        FZ_SAME(&sn, "dem_step3d", st);
    free(was);
    return st;
}

/* the 3D builders: lattice counts and build, the cylindrical core, the cut */
static void dem3z_builders(fz_in *in) {
    fz_snap sn;
    dem_cylinder3d cyl;
    dem_lattice3d L;
    int st, np = -9, nl = -9, capn, capl, k, kept = -9, lkept = -9;
    dem_real r = DMR(fz_chance(in, 220) ? fz_num(in, 0.5, 2) : fz_num(in, -1, 1e6));
    memset(&sn, 0, sizeof sn);
    memset(&cyl, 0, sizeof cyl);
    memset(&L, 0, sizeof L);
    cyl.radius = fz_num(in, 0, 5);
    cyl.z0 = fz_chance(in, 240) ? 0 : fz_num(in, -5, 5);
    cyl.z1 = fz_num(in, 0, 8);
    if (fz_chance(in, 16)) cyl.radius = fz_num(in, -1e9, 1e9);
    st = dem_core_lattice3d(fz_int(in, -1, 3), r, &cyl, &L);
    fz_note("dem_core_lattice3d(r %.17g, R %.17g, z %.17g..%.17g) -> %d", (double)r, cyl.radius, cyl.z0, cyl.z1, st);
    if (st != DEM_OK) return;
    st = dem_lattice_counts3d(&L, &np, &nl);
    fz_note("dem_lattice_counts3d -> %d: %d, %d", st, np, nl);
    if (st != DEM_OK) return;
    FZ_ASSERT(np >= 0 && nl >= 0);
    /* the caller's arrays at their exact lengths when they fit in the fuzzer's memory
       (FZ_ARRAY_MAX entries; the build and the cut are O(np + nl)), else short ones */
    capn = fz_chance(in, 220) && np <= FZ_ARRAY_MAX ? np : fz_int(in, 0, 16);
    capl = fz_chance(in, 220) && nl <= FZ_ARRAY_MAX ? nl : fz_int(in, 0, 40);
    {
        dem_real *x = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
        dem_real *y = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
        dem_real *zz = (dem_real *)fz_alloc((size_t)capn, sizeof(dem_real));
        int *li = (int *)fz_alloc((size_t)capl, sizeof(int)), *lj = (int *)fz_alloc((size_t)capl, sizeof(int));
        int *map = (int *)fz_alloc((size_t)capn, sizeof(int));
        fz_keep(&sn, "x", x, (size_t)capn * sizeof(dem_real)); fz_keep(&sn, "y", y, (size_t)capn * sizeof(dem_real));
        fz_keep(&sn, "z", zz, (size_t)capn * sizeof(dem_real));
        fz_keep(&sn, "li", li, (size_t)capl * sizeof(int)); fz_keep(&sn, "lj", lj, (size_t)capl * sizeof(int));
        st = dem_lattice_build3d(&L, x, y, zz, capn, li, lj, capl);
        fz_note("dem_lattice_build3d(cap %d, %d) -> %d", capn, capl, st);
        if (st == DEM_OK) {
            FZ_ASSERT(np <= capn && nl <= capl);
            for (k = 0; k < np; ++k) FZ_ASSERT(fz_finite((double)x[k]) && fz_finite((double)y[k]) && fz_finite((double)zz[k]));
            for (k = 0; k < nl; ++k) FZ_ASSERT(li[k] >= 0 && li[k] < np && lj[k] >= 0 && lj[k] < np && li[k] != lj[k]);
            fz_drop(&sn);
            fz_keep(&sn, "x", x, (size_t)np * sizeof(dem_real)); fz_keep(&sn, "li", li, (size_t)nl * sizeof(int));
            fz_keep(&sn, "map", map, (size_t)capn * sizeof(int));
            if (fz_chance(in, 16)) cyl.z1 = fz_num(in, -1, 1e300);
            st = dem_cut_cylinder3d(&cyl, np, x, y, zz, nl, li, lj, fz_chance(in, 16) ? NULL : map, &kept, &lkept);
            fz_note("dem_cut_cylinder3d -> %d: %d, %d", st, kept, lkept);
            if (st == DEM_OK) {
                FZ_ASSERT(kept >= 0 && kept <= np && lkept >= 0 && lkept <= nl);
                for (k = 0; k < lkept; ++k) FZ_ASSERT(li[k] >= 0 && li[k] < kept && lj[k] >= 0 && lj[k] < kept);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "dem_cut_cylinder3d", st);
        } else
            FZ_SAME(&sn, "dem_lattice_build3d", st);
        free(x); free(y); free(zz); free(li); free(lj); free(map);
    }
}

static void dem3z_run(fz_in *in) {
    dem3z z;
    int i, k, ops, flags, per_row;
    double r0, speed;
    memset(&z, 0, sizeof z);
    if (fz_chance(in, 24)) {
        dem3z_builders(in);
        return;
    }
    z.n = fz_int(in, 0, D3_N);
    z.nw = fz_int(in, 0, 3);
#define D3_ALLOC(p, cnt, T) (p) = (T *)fz_alloc((size_t)(cnt), sizeof(T))
    D3_ALLOC(z.x, z.n, dem_real); D3_ALLOC(z.y, z.n, dem_real); D3_ALLOC(z.z, z.n, dem_real);
    D3_ALLOC(z.vx, z.n, dem_real); D3_ALLOC(z.vy, z.n, dem_real); D3_ALLOC(z.vz, z.n, dem_real);
    D3_ALLOC(z.qw, z.n, dem_real); D3_ALLOC(z.qx, z.n, dem_real); D3_ALLOC(z.qy, z.n, dem_real);
    D3_ALLOC(z.qz, z.n, dem_real); D3_ALLOC(z.wx, z.n, dem_real); D3_ALLOC(z.wy, z.n, dem_real);
    D3_ALLOC(z.wz, z.n, dem_real); D3_ALLOC(z.fx, z.n, dem_real); D3_ALLOC(z.fy, z.n, dem_real);
    D3_ALLOC(z.fz, z.n, dem_real); D3_ALLOC(z.tx, z.n, dem_real); D3_ALLOC(z.ty, z.n, dem_real);
    D3_ALLOC(z.tz, z.n, dem_real); D3_ALLOC(z.rad, z.n, dem_real); D3_ALLOC(z.mass, z.n, dem_real);
    D3_ALLOC(z.inert, z.n, dem_real); D3_ALLOC(z.fxe, z.n, dem_real); D3_ALLOC(z.fye, z.n, dem_real);
    D3_ALLOC(z.fze, z.n, dem_real); D3_ALLOC(z.txe, z.n, dem_real); D3_ALLOC(z.tye, z.n, dem_real);
    D3_ALLOC(z.tze, z.n, dem_real); D3_ALLOC(z.flag, z.n, unsigned char);
    r0 = fz_num(in, 0.5, 1.5);
    per_row = fz_int(in, 1, 3);
    for (i = 0; i < z.n; ++i) {
        int col = i % per_row, row = (i / per_row) % per_row, layer = i / (per_row * per_row);
        double gap = fz_chance(in, 200) ? 0 : fz_num(in, -0.2, 0.2);
        z.x[i] = DMR(r0 * (1 + 2 * col) + gap * r0);
        z.y[i] = DMR(r0 * (1 + 2 * row));
        z.z[i] = DMR(r0 * (1 + 2 * layer));
        if (fz_chance(in, 12)) z.x[i] = DMR(fz_num(in, 0, 10));
        if (fz_chance(in, 12)) z.z[i] = DMR(fz_num(in, 0, 10));
        z.qw[i] = 1;
        if (fz_chance(in, 16)) { z.qw[i] = DMR(fz_num(in, -1, 1)); z.qx[i] = DMR(fz_num(in, -1, 1)); }
        z.rad[i] = DMR(fz_chance(in, 240) ? r0 : fz_num(in, 0.1, 2));
        z.mass[i] = DMR(fz_chance(in, 240) ? 4.18879 * r0 * r0 * r0 : fz_num(in, 0.1, 5));
        z.inert[i] = DMR(fz_chance(in, 240) ? 0.4 * (double)z.mass[i] * (double)z.rad[i] * (double)z.rad[i]
                                            : fz_num(in, 0.1, 5));
        if (fz_chance(in, 40)) { z.vx[i] = DMR(fz_num(in, -1, 1)); z.vz[i] = DMR(fz_num(in, -1, 1)); }
        if (fz_chance(in, 24)) { z.wy[i] = DMR(fz_num(in, -1, 1)); z.wz[i] = DMR(fz_num(in, -1, 1)); }
        z.flag[i] = (unsigned char)(fz_chance(in, 230) ? 0 : fz_chance(in, 200) ? 1 : fz_u8(in));
        z.fxe[i] = DMR(fz_num(in, -0.1, 0.1)); z.fze[i] = DMR(fz_num(in, -0.1, 0.1));
        z.txe[i] = DMR(fz_num(in, -0.1, 0.1)); z.tze[i] = DMR(fz_num(in, -0.1, 0.1));
    }
    /* bonds: every touching pair, or indices from the input */
    z.bi = (int *)fz_alloc(D3_B, sizeof(int));
    z.bj = (int *)fz_alloc(D3_B, sizeof(int));
    if (fz_chance(in, 180)) {
        for (i = 0; i < z.n && z.nb < D3_B; ++i)
            for (k = i + 1; k < z.n && z.nb < D3_B; ++k) {
                double dx = (double)z.x[k] - (double)z.x[i], dy = (double)z.y[k] - (double)z.y[i];
                double dz = (double)z.z[k] - (double)z.z[i];
                if (dx * dx + dy * dy + dz * dz < 4.4 * r0 * r0) { z.bi[z.nb] = i; z.bj[z.nb] = k; z.nb++; }
            }
    } else {
        z.nb = fz_int(in, 0, 12);
        for (k = 0; k < z.nb; ++k) { z.bi[k] = fz_index(in, z.n); z.bj[k] = fz_index(in, z.n); }
    }
    D3_ALLOC(z.rest, z.nb, dem_real); D3_ALLOC(z.frame, (size_t)z.nb * DEM_BOND_FRAME3D, dem_real);
    D3_ALLOC(z.strength, z.nb, dem_real); D3_ALLOC(z.broken, z.nb, unsigned char);
    for (k = 0; k < z.nb; ++k) z.strength[k] = DMR(fz_chance(in, 240) ? fz_num(in, 0.7, 1.3) : fz_num(in, -1, 1));
    /* walls: a floor, a roof (z) and a side (x); the floor and roof move towards the spheres */
    D3_ALLOC(z.px, z.nw, dem_real); D3_ALLOC(z.py, z.nw, dem_real); D3_ALLOC(z.pz, z.nw, dem_real);
    D3_ALLOC(z.nx, z.nw, dem_real); D3_ALLOC(z.ny, z.nw, dem_real); D3_ALLOC(z.nz, z.nw, dem_real);
    D3_ALLOC(z.wvx, z.nw, dem_real); D3_ALLOC(z.wvy, z.nw, dem_real); D3_ALLOC(z.wvz, z.nw, dem_real);
    D3_ALLOC(z.wmass, z.nw, dem_real); D3_ALLOC(z.wfex, z.nw, dem_real); D3_ALLOC(z.wfey, z.nw, dem_real);
    D3_ALLOC(z.wfez, z.nw, dem_real); D3_ALLOC(z.wfx, z.nw, dem_real); D3_ALLOC(z.wfy, z.nw, dem_real);
    D3_ALLOC(z.wfz, z.nw, dem_real); D3_ALLOC(z.wmode, z.nw, unsigned char);
    speed = fz_num(in, 0, 0.5);
    for (k = 0; k < z.nw; ++k) {
        double top = 0;
        for (i = 0; i < z.n; ++i) if ((double)z.z[i] + (double)z.rad[i] > top) top = (double)z.z[i] + (double)z.rad[i];
        if (k == 0) { z.nz[k] = 1; z.wvz[k] = DMR(speed); }
        if (k == 1) { z.nz[k] = -1; z.pz[k] = DMR(top); z.wvz[k] = DMR(-speed); }
        if (k == 2) { z.nx[k] = 1; }
        if (fz_chance(in, 12)) { z.nx[k] = DMR(fz_num(in, -1, 1)); z.ny[k] = DMR(fz_num(in, -1, 1)); }
        z.wmode[k] = (unsigned char)(fz_chance(in, 220) ? 0 : fz_chance(in, 200) ? 1 : fz_u8(in));
        z.wmass[k] = DMR(fz_num(in, 0.5, 10));
        z.wfex[k] = DMR(fz_num(in, -1, 1)); z.wfez[k] = DMR(fz_num(in, -1, 1));
    }
    {
        static const int caps[] = {0, 1, 3, -1, -2};
        int c = fz_pick(in, 8);
        z.cap = c < 5 ? caps[c] : 6 * z.n + 16;
        if (z.cap == -1) z.cap = 12 * z.n + 64;
        if (z.cap == -2) z.cap = z.n + 1;
        c = fz_pick(in, 4);
        z.bcap = c == 0 ? 0 : c == 1 ? 1 : z.nb;
    }
    D3_ALLOC(z.ci, z.cap, int); D3_ALLOC(z.cj, z.cap, int); D3_ALLOC(z.cb, z.cap, int);
    D3_ALLOC(z.cux, z.cap, dem_real); D3_ALLOC(z.cuy, z.cap, dem_real); D3_ALLOC(z.cuz, z.cap, dem_real);
    D3_ALLOC(z.blist, z.bcap, int);
#undef D3_ALLOC
    flags = (int)fz_u8(in);
    z.s = dem_default_system3d();
    z.s.p.n = z.n; z.s.p.x = z.x; z.s.p.y = z.y; z.s.p.z = z.z;
    z.s.p.vx = z.vx; z.s.p.vy = z.vy; z.s.p.vz = z.vz;
    z.s.p.qw = z.qw; z.s.p.qx = z.qx; z.s.p.qy = z.qy; z.s.p.qz = z.qz;
    z.s.p.wx = z.wx; z.s.p.wy = z.wy; z.s.p.wz = z.wz;
    z.s.p.fx = z.fx; z.s.p.fy = z.fy; z.s.p.fz = z.fz; z.s.p.tx = z.tx; z.s.p.ty = z.ty; z.s.p.tz = z.tz;
    z.s.p.radius = z.rad; z.s.p.mass = z.mass; z.s.p.inertia = z.inert;
    z.s.p.flag = flags & 1 ? z.flag : NULL;
    if (flags & 2) { z.s.p.fx_ext = z.fxe; z.s.p.fy_ext = z.fye; z.s.p.fz_ext = z.fze; }
    if (flags & 32) { z.s.p.tx_ext = z.txe; z.s.p.ty_ext = z.tye; z.s.p.tz_ext = z.tze; }
    z.s.b.n = z.nb; z.s.b.i = z.bi; z.s.b.j = z.bj; z.s.b.rest = z.rest; z.s.b.frame = z.frame;
    z.s.b.broken = z.broken; z.s.b.strength = flags & 4 ? z.strength : NULL;
    z.s.w.n = z.nw; z.s.w.px = z.px; z.s.w.py = z.py; z.s.w.pz = z.pz;
    z.s.w.nx = z.nx; z.s.w.ny = z.ny; z.s.w.nz = z.nz;
    z.s.w.vx = z.wvx; z.s.w.vy = z.wvy; z.s.w.vz = z.wvz; z.s.w.fx = z.wfx; z.s.w.fy = z.wfy; z.s.w.fz = z.wfz;
    if (flags & 8) {
        z.s.w.mode = z.wmode; z.s.w.mass = z.wmass;
        z.s.w.fext_x = z.wfex; z.s.w.fext_y = z.wfey; z.s.w.fext_z = z.wfez;
    }
    z.s.c.cap = z.cap; z.s.c.i = z.ci; z.s.c.j = z.cj; z.s.c.bond = z.cb;
    z.s.c.utx = z.cux; z.s.c.uty = z.cuy; z.s.c.utz = z.cuz;
    z.s.broken_list = z.blist; z.s.broken_cap = z.bcap;
    {
        dem_params3d *q = &z.s.prm;
        double kn = fz_num(in, 10, 1e4);
        q->contact_kn = kn; q->contact_kt = 0.25 * kn;
        q->bond_kn = kn; q->bond_ks = 0.2 * kn; q->bond_kb = 0.2 * kn * r0 * r0; q->bond_kt = 0.1 * kn * r0 * r0;
        q->bond_tensile_strength = fz_chance(in, 200) ? fz_num(in, 0.01, 10) * kn * 1e-3 : HUGE_VAL;
        q->bond_shear_strength = fz_chance(in, 200) ? fz_num(in, 0.01, 10) * kn * 1e-3 : HUGE_VAL;
        q->restitution = fz_num(in, 0.1, 1);
        q->friction = fz_num(in, 0, 1); q->wall_friction = fz_num(in, 0, 1);
        q->local_damping = fz_num(in, 0, 0.9);
        q->skin = fz_num(in, 0.05, 0.5) * r0;
        if (flags & 16) {
            int what = fz_pick(in, 12);
            double v = fz_num(in, 0, 1);
            switch (what) {
            case 0: q->contact_kn = v; break;
            case 1: q->contact_kt = v; break;
            case 2: q->bond_ks = v; break;
            case 3: q->bond_kb = v; break;
            case 4: q->bond_lambda = v; break;
            case 5: q->viscous_damping = v; break;
            case 6: q->gravity_z = -v; break;
            case 7: q->bond_kt = v; break;
            case 8: q->allow_large_dt = fz_int(in, -1, 2); break;
            case 9: q->restitution = v; break;
            case 10: q->skin = v; break;
            default: q->local_damping = v; break;
            }
        }
    }
    dem3z_work(&z, in);
    fz_note("dem3d: n %d, bonds %d, walls %d, cap %d, broken cap %d, flags %d", z.n, z.nb, z.nw, z.cap, z.bcap, flags);

    for (ops = 0; ops < 24 && fz_more(in); ++ops) {
        fz_snap sn;
        int op = fz_pick(in, 12), st;
        long where = -7;
        memset(&sn, 0, sizeof sn);
        switch (op) {
        case 0:
        case 1: /* the checks write nothing of the caller's */
            dem3z_keep(&sn, &z);
            st = op == 0 ? dem_check3d(&z.s, &where) : dem_check_unbonded3d(&z.s, &where);
            fz_note("%s -> %d at %ld", op == 0 ? "dem_check3d" : "dem_check_unbonded3d", st, where);
            FZ_ASSERT(st == DEM_OK ? where == -1 : where >= -1 && where < (z.n > z.nb ? (z.n > z.cap ? z.n : z.cap) : (z.nb > z.cap ? z.nb : z.cap)) + 3);
            FZ_SAME(&sn, "dem_check3d", st);
            break;
        case 2: /* bond at the present positions */
            dem3z_keep(&sn, &z);
            st = dem_bonds_init3d(&z.s);
            fz_note("dem_bonds_init3d -> %d", st);
            if (st == DEM_OK) {
                for (k = 0; k < z.s.b.n; ++k) FZ_ASSERT(z.rest[k] > 0 && fz_finite((double)z.rest[k]) && !z.broken[k]);
                fz_drop(&sn);
            } else
                FZ_SAME(&sn, "dem_bonds_init3d", st);
            break;
        case 3: { /* dem_prepare3d: dem_check3d's statuses change nothing */
            int chk = dem_check3d(&z.s, NULL);
            dem3z_keep(&sn, &z);
            st = dem_prepare3d(&z.s);
            fz_note("dem_prepare3d -> %d (dem_check3d %d)", st, chk);
            if (chk != DEM_OK) {
                FZ_ASSERT(st == chk);
                FZ_SAME(&sn, "dem_prepare3d", st);
            } else {
                if (st == DEM_OK) dem3z_finite(&z);
                fz_drop(&sn);
            }
            break;
        }
        case 4:
        case 5: { /* steps */
            int steps = op == 4 ? 1 : fz_int(in, 1, 200);
            double dt = dem3z_dt(in, &z);
            for (k = 0; k < steps; ++k)
                if (dem3z_step(&z, dt) != DEM_OK) break;
            fz_note("dem3d: %d of %d steps, t %.17g, %ld broken", k, steps, z.s.t, z.s.n_broken_total);
            break;
        }
        case 6: { /* read-backs */
            dem_stats3d es;
            dem_bond_state3d bs;
            double dc = -3;
            int kb = fz_index(in, z.nb);
            dem3z_keep(&sn, &z);
            st = dem_get_stats3d(&z.s, &es);
            fz_note("dem_get_stats3d -> %d", st);
            st = dem_critical_dt3d(&z.s, &dc);
            fz_note("dem_critical_dt3d -> %d, %.17g", st, dc);
            FZ_ASSERT(st == DEM_OK ? dc > 0 : dc == -3);
            st = dem_bond_state_of3d(&z.s, kb, &bs);
            fz_note("dem_bond_state_of3d(%d) -> %d", kb, st);
            FZ_SAME(&sn, "a 3D read-back", st);
            break;
        }
        case 7: { /* the host changes something */
            int what = fz_pick(in, 20), i2 = z.n ? fz_pick(in, z.n) : 0, k2 = z.nb ? fz_pick(in, z.nb) : 0;
            double v = fz_num(in, -1, 1);
            fz_note("dem3d host change %d at %d/%d: %.17g", what, i2, k2, v);
            switch (what) {
            case 0: if (z.n) z.x[i2] = DMR(v * 3); break;
            case 1: if (z.n) z.vz[i2] = DMR(v); break;
            case 2: if (z.n) z.rad[i2] = DMR(v); break;
            case 3: if (z.n) z.mass[i2] = DMR(v); break;
            case 4: if (z.n) z.inert[i2] = DMR(v); break;
            case 5: if (z.n) z.flag[i2] = (unsigned char)fz_u8(in); break;
            case 6: if (z.nb) z.bi[k2] = fz_index(in, z.n); break;
            case 7: if (z.nb) z.bj[k2] = fz_index(in, z.n); break;
            case 8: if (z.nb) z.broken[k2] = (unsigned char)fz_u8(in); break;
            case 9: if (z.nb) z.rest[k2] = DMR(v); break;
            case 10: if (z.cap) { int e = fz_pick(in, z.cap); z.ci[e] = fz_index(in, z.n); z.cj[e] = fz_chance(in, 128) ? fz_index(in, z.n) : -1 - fz_pick(in, z.nw + 2); z.cb[e] = fz_index(in, z.nb); } break;
            case 11: z.s.c.n = fz_int(in, -1, z.cap + 1); break;
            case 12: if (z.nw) z.nz[fz_pick(in, z.nw)] = DMR(v); break;
            case 13: if (z.nw) z.wvz[fz_pick(in, z.nw)] = DMR(v * 10); break;
            case 14: if (z.n) z.qy[i2] = DMR(v); break;
            case 15: if (z.nb) z.frame[(size_t)k2 * DEM_BOND_FRAME3D + (size_t)fz_pick(in, DEM_BOND_FRAME3D)] = DMR(v * 2); break;
            case 16: z.s.prm.allow_large_dt = fz_int(in, 0, 1); break;
            case 17: z.s.p.n = fz_int(in, 0, z.n); break;
            case 18: z.s.b.n = fz_int(in, 0, z.nb); break;
            default: if (z.n) z.tze[i2] = DMR(v * 100); break;
            }
            break;
        }
        case 8: /* a new work block */
            dem3z_work(&z, in);
            fz_note("dem3d work %zu bytes at %p", z.s.work_bytes, z.s.work);
            break;
        case 9:
            dem3z_builders(in);
            break;
        case 10: { /* broken-bond list and contact capacity views */
            int what = fz_pick(in, 3);
            fz_note("dem3d list change %d", what);
            if (what == 0) z.s.broken_cap = fz_int(in, -1, z.bcap);
            if (what == 1) z.s.broken_list = z.s.broken_list ? NULL : z.blist;
            if (what == 2) z.s.c.cap = fz_int(in, 0, z.cap);
            break;
        }
        default: { /* bonds, prepare, a run: the normal path */
            st = dem_bonds_init3d(&z.s);
            if (st == DEM_OK) st = dem_prepare3d(&z.s);
            fz_note("dem3d set-up -> %d", st);
            if (st == DEM_OK) {
                double dt = dem3z_dt(in, &z);
                int steps = fz_int(in, 1, 200);
                for (k = 0; k < steps; ++k)
                    if (dem3z_step(&z, dt) != DEM_OK) break;
                fz_note("dem3d: %d of %d steps, t %.17g, %ld broken", k, steps, z.s.t, z.s.n_broken_total);
            }
            break;
        }
        }
    }
    free(z.x); free(z.y); free(z.z); free(z.vx); free(z.vy); free(z.vz); free(z.qw); free(z.qx); free(z.qy);
    free(z.qz); free(z.wx); free(z.wy); free(z.wz); free(z.fx); free(z.fy); free(z.fz); free(z.tx); free(z.ty);
    free(z.tz); free(z.rad); free(z.mass); free(z.inert); free(z.fxe); free(z.fye); free(z.fze); free(z.txe);
    free(z.tye); free(z.tze); free(z.flag); free(z.bi); free(z.bj); free(z.blist); free(z.rest); free(z.frame);
    free(z.strength); free(z.broken); free(z.px); free(z.py); free(z.pz); free(z.nx); free(z.ny); free(z.nz);
    free(z.wvx); free(z.wvy); free(z.wvz); free(z.wmass); free(z.wfex); free(z.wfey); free(z.wfez); free(z.wfx);
    free(z.wfy); free(z.wfz); free(z.wmode); free(z.ci); free(z.cj); free(z.cb); free(z.cux); free(z.cuy);
    free(z.cuz); free(z.raw);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fz_in in;
    unsigned part;
    if (fz_tracing < 0) fz_tracing = getenv("FUZZ_API_TRACE") != NULL;
    in.d = data;
    in.n = size;
    in.k = 0;
    fz_log_len = 0;
    fz_log[0] = '\0';
    part = fz_u8(&in);
    switch (part % 7) {
    case 0: cdz_run(&in); break;
    case 1: demz_run(&in); break;
    case 2: lbmz_run(&in, part >= 192 ? 2 : part >= 128); break;
    case 3: cells_run(&in); break;
    case 4: analytic_run(&in); break;
    case 5: lbm3z_run(&in); break;
    default: dem3z_run(&in); break;
    }
    return 0;
}
