/* coaldiff.h - particle-scale gas diffusion and desorption, header-only C99.

   WHAT IT MODELS
   Every particle i of a packing carries a gas concentration c[i] (an amount per
   unit cell measure: per unit area in 2D, per unit volume in 3D) and a cell
   measure m[i]. Touching particles i, j are joined by a link of conductance
   g_ij (the paper's particle-scale diffusion coefficient D_p). In one time
   step dt a link moves the amount

       q_ij = g_ij (c_i - c_j) dt                                  (paper eq. 1)

   from i to j, and each particle's concentration changes by its net amount
   divided by its cell measure. This is explicit Euler for

       m_i dc_i/dt = sum_j g_ij (c_j - c_i) + k_i (c_env,i - c_i)   (exposed)

   A particle has one of three roles:
     CD_FREE     exchanges along its links only;
     CD_FIXED    held at its concentration (a reservoir, e.g. a boundary row);
                 what flows into it has left the sample ("released");
     CD_EXPOSED  free, and also exchanges with an outside environment of
                 concentration c_env[i] through the conductance k_env[i];
                 what flows out to the environment is released.
   So, at any time, held + released = initial, to round-off (cd_held()).
   Where it left is kept too if p.released_each is set: every method adds
   each particle's part (its sum is s.released to round-off), which is what
   a host hands to a fluid next to the particle (examples/crush_fluid.c).
   With CD_REAL float a concentration cannot take up a change below its
   resolution: the amount so created or lost is counted in s.rounding
   (held + released - rounding = initial to float round-off, ~1e-9 relative
   after 1e4 steps, while rounding itself reaches ~1e-5). The Euler step
   counts it particle by particle; RKL2 and the implicit steps count the
   difference between the amount held after the step and before it less what
   left (one extra pass in float builds), which for them also holds the CG
   solve's residual. In double builds it is not
   tracked (it stays 0, and held + released = initial to ~1e-14 relative
   over 1e5 steps).

   On the regular hexagonal packing of radius-r disks with cell area
   A = (sqrt(3)/2)(2r)^2 = 2 sqrt(3) r^2, the scheme is a consistent
   discretisation of dc/dt = D_m lap(c) with D_m = sqrt(3) D_p (paper eq. 2).
   Derivation: for a smooth field, sum_j (c_j - c_i) over the six neighbours at
   distance d = 2r is (1/2) sum_j (e_j . grad)^2 c = (1/2)(6 d^2 / 2) lap c
   = 6 r^2 lap c, so dc/dt = (D_p / A) 6 r^2 lap c = sqrt(3) D_p lap c.

   STABILITY
   The explicit step is a convex combination of old values (hence positive,
   bounded by the old extremes, and stable) when, for every non-fixed i,
       dt <= m_i / (sum_j g_ij + k_i)                  = cd_stable_dt()
   (Gershgorin's bound on the step's matrix). The L2 stability limit
   2/lambda_max is larger (by 4/3 on the interior of the hexagonal lattice),
   but between the two the step is no longer monotone and can create negative
   concentrations, so steps above cd_stable_dt() are refused with
   CD_ERR_UNSTABLE and change nothing.

   INTEGRATORS (cd_step with a cd_method; cd_advance to cover any dt)
     CD_EULER           explicit, dt <= dt_max; positive; first order. cd_advance
                        sub-cycles: the fewest equal steps <= dt_max.
     CD_RKL2            Runge-Kutta-Legendre super-time-stepping (Meyer, Balsara,
                        Aslam 2014): s stages cover dt <= dt_max (s^2+s-2)/4, so
                        a step of 100 dt_max costs 19 rate evaluations; second
                        order for a fixed s; not positivity-preserving.
     CD_BACKWARD_EULER  implicit, any dt; positive (an M-matrix); first order.
     CD_CRANK_NICOLSON  implicit, any dt; second order; positive for dt <= 2 dt_max.
   The implicit steps solve (M + theta dt L) x = rhs by conjugate gradients
   (Jacobi preconditioner, matrix-free on the links) to s.cg_tol relative
   residual, within s.cg_max_iter iterations or CD_ERR_NO_CONVERGENCE with
   nothing changed. Every method books the amount that leaves exactly as its
   own update moves it, so held + released = initial holds for all of them
   (to round-off; implicit: to the CG residual). Orders and budgets are
   checked against the exact semi-discrete solution in tests/test_integrators.c.

   CRANK'S ANALYTIC SOLUTIONS (plain double, independent of CD_REAL)
   Cylinder of radius a (paper eqs. 11-12, Crank 5.22 and 5.52), tau = D t / a^2:
     M_t/M_inf = 1 - sum_n (4/alpha_n^2) e^{-alpha_n^2 tau}, alpha_n the roots of J0;
     the short-time series below tau = 0.01; tau_1/2 = 0.0630581942. J0, J1 and
     their roots are computed here (accurate to ~3e-16 absolute; no GSL).
   Plane sheet 0 < x < l, c = C1 at x = 0, C2 at x = l, C0 inside at t = 0,
   tau = D t / l^2 (Crank, The Mathematics of Diffusion, 2nd ed., 4.3):
     profile   c(x,t) = C1 + (C2-C1) x/l
                 + (2/pi) sum_n (C2 cos(n pi) - C1)/n sin(n pi x/l) e^{-n^2 pi^2 tau}
                 + (4 C0/pi) sum_m 1/(2m+1) sin((2m+1) pi x/l) e^{-(2m+1)^2 pi^2 tau}
                                          (paper eq. 5, with its '+ exp' read as '* exp')
     loss      M_t/M_inf = 1 - (8/pi^2) sum_m e^{-(2m+1)^2 pi^2 tau}/(2m+1)^2   (eq. 6)
               (the same curve for C1 != C2: the even modes carry no net amount)
     short t   M_t/M_inf = 4 sqrt(tau) [1/sqrt(pi) + 2 sum_n (-1)^n ierfc(n/(2 sqrt(tau)))]
               (Crank 4.20 with the half thickness l/2)
     half time tau_1/2 = 0.04918268488... (root of eq. 6 = 1/2, cd_sheet_half_tau)
               eq. 7 (power 9): -ln(pi^2/16 - (pi^2/16)^9/9)/pi^2 = 0.04918746...,
               9.7e-5 relative above the root (cd_sheet_half_tau_closed).
   Truncation: after N terms of eq. 6 the omitted tail is at most
       (8/pi^2) e^{-(2N+1)^2 pi^2 tau} / ((2N+1)^2 (1 - e^{-4(2N+1) pi^2 tau}))
   (cd_sheet_loss_tail); the short-time series alternates with decreasing terms,
   so its error is below the first omitted term. cd_sheet_loss(tau, tol) picks
   the series and the number of terms that meet tol.

   API, IN THE ORDER A USER CALLS IT
     cd_system s = cd_default_system();    then point s.p / s.l at your arrays
     cd_check_work_ints(n, nlinks)          ints of scratch that cd_check needs
     cd_check(&s, iwork, &where)            full validation (ranges, self and
                                            duplicate links, signs, finiteness)
     cd_prepare(&s, work)                   computes s.dt_max; call again after
                                            changing links, g, m or k_env
     cd_stable_dt(&s, work)                 the limit itself, without storing it
     cd_work_reals(method, n)               reals of scratch a step needs
     cd_step(&s, CD_EULER, dt, work)        one step (or cd_step_euler, cd_step_rkl2,
                                            cd_step_backward_euler, cd_step_crank_nicolson)
     cd_advance(&s, method, dt, work)       covers dt: Euler sub-cycles, RKL2 picks
                                            its stages (cd_rkl2_stages), implicit one step
     cd_held(&s), s.released                bookkeeping (and p.released_each[i], optional)
     cd_status_message(status)              text for any status
     cd_sheet_loss(tau, tol), cd_sheet_loss_terms(tau, N), cd_sheet_loss_tail,
     cd_sheet_loss_short(tau, N), cd_sheet_profile(xi, tau, C0, C1, C2, N),
     cd_sheet_half_tau(), cd_sheet_half_tau_closed()
     cd_cylinder_loss(tau, tol), cd_cylinder_loss_terms(tau, N), cd_cylinder_loss_tail,
     cd_cylinder_loss_short(tau, K), cd_cylinder_profile(rho, tau, C0, C1, N),
     cd_cylinder_half_tau(); cd_bessel_j0(x), cd_bessel_j1(x), cd_bessel_j0_zero(n),
     cd_bessel_j0_zeros(n, alpha)   (formulas, truncation and accuracy: the
                                     cylinder section near the end of this file)

   CONFIGURATION (define before including)
     CD_REAL      floating type of concentrations, measures and conductances
                  (default double; float halves the memory traffic). Budgets
                  (held, released) are always accumulated in double.
     CD_FN        function attributes (default static inline); a CUDA or
                  OpenMP host may redefine it.

   EXAMPLE
     double c[N], m[N]; unsigned char role[N]; int li[L], lj[L]; double work[N];
     cd_system s = cd_default_system();
     s.p.n = N; s.p.c = c; s.p.measure = m; s.p.role = role;
     s.l.n = L; s.l.i = li; s.l.j = lj; s.l.g = NULL; s.l.g_all = 6.0;
     int st = cd_prepare(&s, work);
     while (st == CD_OK && t < t_end) { st = cd_step(&s, CD_EULER, s.dt_max, work); t += s.dt_max; }
     if (st) fprintf(stderr, "%s\n", cd_status_message(st));

   LICENCE: MIT, see the end of this file.
*/
#ifndef COALDIFF_H
#define COALDIFF_H

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#define CD_VERSION_MAJOR 0
#define CD_VERSION_MINOR 1

#ifndef CD_REAL
#define CD_REAL double
#endif
#ifndef CD_FN
#define CD_FN static inline
#endif
#if defined(__cplusplus)
#define CD_RESTRICT __restrict
#else
#define CD_RESTRICT restrict
#endif

typedef CD_REAL cd_real;

/* ---- statuses: one list, so every code has a stable name, number and text */
#define CD__STATUS_LIST(X)                                                              \
    X(CD_OK, 0, "ok")                                                                    \
    X(CD_ERR_INVALID_ARGUMENT, -1, "invalid argument (null pointer, negative count, or a time step that is negative or not finite)") \
    X(CD_ERR_UNSTABLE, -2, "time step above the explicit stability limit cd_stable_dt(); nothing was changed") \
    X(CD_ERR_NOT_PREPARED, -3, "the system has no stability limit yet: call cd_prepare() after setting its arrays") \
    X(CD_ERR_INDEX_RANGE, -4, "a link names a particle index outside [0, n)")            \
    X(CD_ERR_SELF_LINK, -5, "a link joins a particle to itself")                         \
    X(CD_ERR_DUPLICATE_LINK, -6, "two links join the same pair of particles")            \
    X(CD_ERR_NEGATIVE_CONDUCTANCE, -7, "a link conductance or exposure coefficient is negative") \
    X(CD_ERR_BAD_MEASURE, -8, "a cell measure (area or volume) is zero or negative")     \
    X(CD_ERR_NON_FINITE, -9, "a concentration, measure, conductance or coefficient is NaN or infinite") \
    X(CD_ERR_BAD_ROLE, -10, "a role is not CD_FREE, CD_FIXED or CD_EXPOSED")             \
    X(CD_ERR_NO_ENVIRONMENT, -11, "a particle is CD_EXPOSED but k_env or c_env is NULL")  \
    X(CD_ERR_BAD_METHOD, -12, "unknown integration method")                            \
    X(CD_ERR_NO_CONVERGENCE, -13, "the implicit step's conjugate gradients did not reach cg_tol in cg_max_iter iterations; nothing was changed")

enum {
#define CD__ENUM(name, value, text) name = value,
    CD__STATUS_LIST(CD__ENUM)
#undef CD__ENUM
    CD__STATUS_END
};

/* particle roles */
enum { CD_FREE = 0, CD_FIXED = 1, CD_EXPOSED = 2 };

/* integration methods (cd_step, cd_advance) */
typedef enum cd_method {
    CD_EULER = 0,          /* explicit Euler, dt <= dt_max: positive, first order */
    CD_RKL2 = 1,           /* Runge-Kutta-Legendre super-time-stepping: s stages, stable for
                              dt <= dt_max (s^2 + s - 2)/4, second order, not positivity-proof */
    CD_BACKWARD_EULER = 2, /* implicit, any dt: positive, first order */
    CD_CRANK_NICOLSON = 3  /* implicit, any dt: second order, positive for dt <= 2 dt_max */
} cd_method;

/* ---- views on the caller's arrays ---------------------------------------- */

typedef struct cd_particles {
    int n;                       /* number of particles */
    cd_real *c;                  /* concentration, amount per unit measure; updated in place */
    const cd_real *measure;      /* cell measure (area in 2D), > 0; NULL: all measure_all */
    cd_real measure_all;
    const unsigned char *role;   /* CD_FREE / CD_FIXED / CD_EXPOSED; NULL: all CD_FREE */
    const cd_real *k_env;        /* exposed only: conductance to the environment (as g) */
    const cd_real *c_env;        /* exposed only: environment concentration */
    double *released_each;       /* optional: amount each particle released, added to by every
                                    step (fixed: what flowed in; exposed: what left to the
                                    environment; free: 0); NULL: not kept (no cost) */
} cd_particles;

typedef struct cd_links {
    int n;                       /* number of links */
    const int *i, *j;            /* the two particles of each link */
    const cd_real *g;            /* conductance per link (D_p); NULL: all g_all */
    cd_real g_all;
} cd_links;

typedef struct cd_system {
    cd_particles p;
    cd_links l;
    cd_real dt_max;              /* stability limit, set by cd_prepare(); 0 = not prepared */
    double released;             /* amount that left through fixed and exposed particles */
    double rounding;             /* amount created by rounding c to a float CD_REAL (else 0) */
    double cg_tol;               /* implicit steps: relative residual of the CG solve (1e-12) */
    int cg_max_iter;             /* implicit steps: most CG iterations per step (10000) */
    int last_iterations;         /* CG iterations (implicit) or stages (RKL2) of the last step */
} cd_system;

/* ---- status text ---------------------------------------------------------- */

CD_FN const char *cd_status_message(int status) {
    switch (status) {
#define CD__CASE(name, value, text) case value: return #name ": " text;
        CD__STATUS_LIST(CD__CASE)
#undef CD__CASE
    default: return "unknown coaldiff status";
    }
}

/* ---- set-up ---------------------------------------------------------------- */

/* An empty system: no particles, no links, unit measure and conductance. */
CD_FN cd_system cd_default_system(void) {
    cd_system s;
    memset(&s, 0, sizeof s);
    s.p.measure_all = 1;
    s.l.g_all = 1;
    s.cg_tol = 1e-12;
    s.cg_max_iter = 10000;
    return s;
}

CD_FN int cd__finite(double v) { return v == v && v - v == 0; }

CD_FN cd_real cd__measure(const cd_particles *p, int i) {
    return p->measure ? p->measure[i] : p->measure_all;
}
CD_FN int cd__role(const cd_particles *p, int i) {
    return p->role ? (int)p->role[i] : (int)CD_FREE;
}

CD_FN int cd__check_views(const cd_system *s) {
    if (!s || s->p.n < 0 || s->l.n < 0) return CD_ERR_INVALID_ARGUMENT;
    if (s->p.n > 0 && !s->p.c) return CD_ERR_INVALID_ARGUMENT;
    if (s->l.n > 0 && (!s->l.i || !s->l.j)) return CD_ERR_INVALID_ARGUMENT;
    return CD_OK;
}

/* Scratch ints that cd_check needs: a compressed adjacency to find duplicates. */
CD_FN size_t cd_check_work_ints(int n_particles, int n_links) {
    return 2 * (size_t)(n_particles > 0 ? n_particles : 0) + 1 + (size_t)(n_links > 0 ? n_links : 0);
}

/* Per-particle part of cd_check: roles, measures, concentrations, environment. */
CD_FN int cd__check_particles(const cd_particles *p, int *where) {
    int i;
    for (i = 0; i < p->n; ++i) {
        int r = cd__role(p, i);
        cd_real m = cd__measure(p, i);
        *where = i;
        if (r != CD_FREE && r != CD_FIXED && r != CD_EXPOSED) return CD_ERR_BAD_ROLE;
        if (!cd__finite(m) || !cd__finite(p->c[i])) return CD_ERR_NON_FINITE;
        if (!(m > 0)) return CD_ERR_BAD_MEASURE;
        if (r == CD_EXPOSED) {
            if (!p->k_env || !p->c_env) return CD_ERR_NO_ENVIRONMENT;
            if (!cd__finite(p->k_env[i]) || !cd__finite(p->c_env[i])) return CD_ERR_NON_FINITE;
            if (p->k_env[i] < 0) return CD_ERR_NEGATIVE_CONDUCTANCE;
        }
    }
    return CD_OK;
}

/* Per-link part of cd_check: ranges, self links, conductances. */
CD_FN int cd__check_links(const cd_links *l, int n, int *where) {
    int k;
    if (!l->g && (!cd__finite(l->g_all) || l->g_all < 0)) {
        *where = -1;
        return cd__finite(l->g_all) ? CD_ERR_NEGATIVE_CONDUCTANCE : CD_ERR_NON_FINITE;
    }
    for (k = 0; k < l->n; ++k) {
        int a = l->i[k], b = l->j[k];
        *where = k;
        if (a < 0 || a >= n || b < 0 || b >= n) return CD_ERR_INDEX_RANGE;
        if (a == b) return CD_ERR_SELF_LINK;
        if (l->g) {
            if (!cd__finite(l->g[k])) return CD_ERR_NON_FINITE;
            if (l->g[k] < 0) return CD_ERR_NEGATIVE_CONDUCTANCE;
        }
    }
    return CD_OK;
}

/* Duplicate pairs, in O(n + links): bucket every link under its smaller
   particle (a compressed adjacency), then mark the larger partners bucket by
   bucket. Links must already be in range and not self links. */
CD_FN int cd__check_duplicates(const cd_links *l, int n, int *work, int *where) {
    int *start = work, *partner = work + n + 1, *mark = partner + l->n;
    int a, k, e;
    memset(start, 0, sizeof(int) * ((size_t)n + 1));
    for (k = 0; k < l->n; ++k) start[(l->i[k] < l->j[k] ? l->i[k] : l->j[k]) + 1]++;
    for (a = 0; a < n; ++a) start[a + 1] += start[a];
    for (k = 0; k < l->n; ++k) { /* start[lo] runs ahead as a fill cursor ... */
        int lo = l->i[k] < l->j[k] ? l->i[k] : l->j[k];
        partner[start[lo]++] = l->i[k] + l->j[k] - lo;
    }
    for (a = n; a > 0; --a) start[a] = start[a - 1]; /* ... and is shifted back */
    start[0] = 0;
    for (a = 0; a < n; ++a) mark[a] = -1;
    for (a = 0; a < n; ++a)
        for (e = start[a]; e < start[a + 1]; ++e) {
            if (mark[partner[e]] == a) { /* report the later link of the pair */
                for (k = l->n - 1; k > 0; --k)
                    if (l->i[k] + l->j[k] == a + partner[e] &&
                        (l->i[k] == a || l->j[k] == a)) break;
                *where = k;
                return CD_ERR_DUPLICATE_LINK;
            }
            mark[partner[e]] = a;
        }
    return CD_OK;
}

/* Full validation of a system's inputs. On failure *where (if not NULL) is the
   offending particle or link index (-1 for g_all). iwork holds
   cd_check_work_ints(n, links) ints. Changes nothing of the caller's data. */
CD_FN int cd_check(const cd_system *s, int *iwork, int *where) {
    int w = -1, st = cd__check_views(s);
    if (st == CD_OK && s->p.n > 0 && !s->p.measure && !(cd__finite(s->p.measure_all)))
        st = CD_ERR_NON_FINITE;
    if (st == CD_OK) st = cd__check_particles(&s->p, &w);
    if (st == CD_OK) st = cd__check_links(&s->l, s->p.n, &w);
    if (st == CD_OK && s->l.n > 0) {
        if (!iwork) st = CD_ERR_INVALID_ARGUMENT;
        else st = cd__check_duplicates(&s->l, s->p.n, iwork, &w);
    }
    if (where) *where = st == CD_OK ? -1 : w;
    return st;
}

/* The largest dt for which the explicit step stays a convex combination:
   min over non-fixed particles of m_i / (sum of its conductances + k_env).
   work holds n reals. Returns HUGE_VAL when nothing exchanges, 0 on invalid
   input (see cd_prepare for the status). */
CD_FN int cd__stable_dt(const cd_system *s, cd_real *work, double *dt_out) {
    const cd_particles *p = &s->p;
    const cd_links *l = &s->l;
    double dt = HUGE_VAL;
    int i, k, w;
    int st = cd__check_views(s);
    if (st) return st;
    if (p->n > 0 && !work) return CD_ERR_INVALID_ARGUMENT;
    if ((st = cd__check_links(l, p->n, &w)) != CD_OK) return st;
    for (i = 0; i < p->n; ++i) work[i] = 0;
    for (k = 0; k < l->n; ++k) {
        cd_real g = l->g ? l->g[k] : l->g_all;
        work[l->i[k]] += g;
        work[l->j[k]] += g;
    }
    for (i = 0; i < p->n; ++i) {
        int r = cd__role(p, i);
        cd_real m = cd__measure(p, i), d = work[i];
        if (r != CD_FREE && r != CD_FIXED && r != CD_EXPOSED) return CD_ERR_BAD_ROLE;
        if (!cd__finite(m)) return CD_ERR_NON_FINITE;
        if (!(m > 0)) return CD_ERR_BAD_MEASURE;
        if (r == CD_FIXED) continue;
        if (r == CD_EXPOSED) {
            if (!p->k_env || !p->c_env) return CD_ERR_NO_ENVIRONMENT;
            if (!cd__finite(p->k_env[i])) return CD_ERR_NON_FINITE;
            if (p->k_env[i] < 0) return CD_ERR_NEGATIVE_CONDUCTANCE;
            d += p->k_env[i];
        }
        if (!cd__finite(d)) return CD_ERR_NON_FINITE;
        if (d > 0 && (double)m / d < dt) dt = (double)m / d;
    }
    *dt_out = dt;
    return CD_OK;
}

CD_FN double cd_stable_dt(const cd_system *s, cd_real *work) {
    double dt = 0;
    return cd__stable_dt(s, work, &dt) == CD_OK ? dt : 0.0;
}

/* Computes and stores s->dt_max. Validates what it reads on the way (link
   ranges, conductance signs, measures, roles, environment arrays); duplicates
   and concentrations are cd_check's. On failure s->dt_max is left as it was. */
CD_FN int cd_prepare(cd_system *s, cd_real *work) {
    double dt = 0;
    int st = cd__stable_dt(s, work, &dt);
    if (st == CD_OK) {
        cd_real v = (cd_real)dt;
        /* never round the limit up: a float cast may land above it */
        while ((double)v > dt) v -= v * (sizeof(cd_real) < sizeof(double) ? FLT_EPSILON : DBL_EPSILON);
        s->dt_max = v;
    }
    return st;
}

/* ---- stepping -------------------------------------------------------------- */

/* Amount held by the non-fixed particles: sum of m_i c_i, in double. */
CD_FN double cd_held(const cd_system *s) {
    double held = 0;
    int i;
    for (i = 0; i < s->p.n; ++i)
        if (cd__role(&s->p, i) != CD_FIXED) held += (double)cd__measure(&s->p, i) * s->p.c[i];
    return held;
}


CD_FN size_t cd_work_reals(cd_method method, int n_particles) {
    size_t n = (size_t)(n_particles > 0 ? n_particles : 0);
    switch (method) {
    case CD_RKL2: return 8 * n; /* 5 n, and 3 n for the per-particle release (released_each) */
    case CD_BACKWARD_EULER: case CD_CRANK_NICOLSON: return 6 * n;
    default: return n;
    }
}

/* The link kernel: dn[i] += sum over links of the amount moved into i,
   q = dt g (c_i - c_j) per link (paper eq. 1). Consecutive links that share
   their first particle (as the packing builders list them) sum its amount in
   a register: the read-modify-write of dn[] is what bounds this loop, not
   memory bandwidth (bench/bench_links.c). Correct for links in any order. */
CD_FN void cd__link_amounts(const cd_links *l, const cd_real *CD_RESTRICT c,
                            cd_real *CD_RESTRICT dn, cd_real dt) {
    const int *CD_RESTRICT li = l->i;
    const int *CD_RESTRICT lj = l->j;
    const cd_real *CD_RESTRICT g = l->g;
    cd_real dtg = dt * l->g_all;
    int k = 0, nl = l->n;
    while (k < nl) {
        int a = li[k];
        cd_real ca = c[a], acc = 0;
        if (g) {
            do {
                cd_real q = dt * g[k] * (ca - c[lj[k]]);
                acc -= q;
                dn[lj[k]] += q;
            } while (++k < nl && li[k] == a);
        } else {
            do {
                cd_real q = dtg * (ca - c[lj[k]]);
                acc -= q;
                dn[lj[k]] += q;
            } while (++k < nl && li[k] == a);
        }
        dn[a] += acc;
    }
}

/* True when cd_real is narrower than double, so that rounding a concentration
   can swallow a change (tracked in s->rounding). */
#define CD__NARROW (sizeof(cd_real) < sizeof(double))

/* Adds dn * inv_m to *c; in narrow builds returns the amount the rounding of
   *c created (m (c_new - c_old) - dn, in double), else 0. */
CD_FN double cd__add_amount(cd_real *c, cd_real dn, cd_real inv_m, cd_real m) {
    cd_real old = *c;
    *c = old + dn * inv_m;
    return CD__NARROW ? (double)m * ((double)*c - (double)old) - (double)dn : 0.0;
}

/* The caller's particle arrays as restrict locals: a store to c[] cannot
   change role[] or measure[], so the loop keeps them in registers. */
typedef struct cd__apply_ctx {
    cd_real *CD_RESTRICT c;
    const unsigned char *CD_RESTRICT role;
    const cd_real *CD_RESTRICT measure;
    const cd_real *CD_RESTRICT k_env;
    const cd_real *CD_RESTRICT c_env;
    double *CD_RESTRICT each;
    cd_real measure_all, inv_all, dt;
} cd__apply_ctx;

/* Applies the amount dn to particle i by its role; adds what it released to
   *released and returns the rounding gain. */
CD_FN double cd__apply_one(const cd__apply_ctx *x, int i, cd_real dn, double *released) {
    int r = x->role ? (int)x->role[i] : (int)CD_FREE;
    cd_real m = x->measure ? x->measure[i] : x->measure_all;
    cd_real inv = x->measure ? 1 / m : x->inv_all; /* uniform: a multiply, not a divide */
    if (r == CD_FREE) return cd__add_amount(&x->c[i], dn, inv, m);
    if (r == CD_FIXED) {
        *released += dn;
        if (x->each) x->each[i] += dn;
        return 0;
    }
    if (r == CD_EXPOSED) {
        cd_real out = x->dt * x->k_env[i] * (x->c[i] - x->c_env[i]);
        *released += out;
        if (x->each) x->each[i] += out;
        return cd__add_amount(&x->c[i], dn - out, inv, m);
    }
    return 0; /* other roles cannot pass cd_prepare */
}

/* Applies the amounts dn to the concentrations by role and adds the amount
   released this step (into fixed particles and to the environment) and the
   rounding gain to the system's budgets. Four partial sums keep the
   rounding budget of float builds off the critical path. */
CD_FN void cd__apply_amounts(cd_system *s, const cd_real *CD_RESTRICT dn, cd_real dt) {
    cd__apply_ctx x;
    double released = 0, r0 = 0, r1 = 0, r2 = 0, r3 = 0;
    int i = 0, n = s->p.n;
    x.c = s->p.c; x.role = s->p.role; x.measure = s->p.measure;
    x.k_env = s->p.k_env; x.c_env = s->p.c_env; x.each = s->p.released_each;
    x.measure_all = s->p.measure_all; x.inv_all = 1 / s->p.measure_all; x.dt = dt;
    for (; i + 4 <= n; i += 4) {
        r0 += cd__apply_one(&x, i, dn[i], &released);
        r1 += cd__apply_one(&x, i + 1, dn[i + 1], &released);
        r2 += cd__apply_one(&x, i + 2, dn[i + 2], &released);
        r3 += cd__apply_one(&x, i + 3, dn[i + 3], &released);
    }
    for (; i < n; ++i) r0 += cd__apply_one(&x, i, dn[i], &released);
    s->released += released;
    s->rounding += (r0 + r1) + (r2 + r3);
}

CD_FN int cd__step_guard(const cd_system *s, cd_real dt, const cd_real *work) {
    int st = cd__check_views(s);
    if (st) return st;
    if (!(dt >= 0) || !cd__finite(dt) || (s->p.n > 0 && !work)) return CD_ERR_INVALID_ARGUMENT;
    if (!(s->dt_max > 0)) return CD_ERR_NOT_PREPARED;
    if (dt > s->dt_max) return CD_ERR_UNSTABLE;
    return CD_OK;
}

/* One explicit Euler step of size dt <= s->dt_max. work: cd_work_reals(CD_EULER, n). */
CD_FN int cd_step_euler(cd_system *s, cd_real dt, cd_real *work) {
    int st = cd__step_guard(s, dt, work);
    if (st) return st;
    if (s->p.n == 0 || !work) return CD_OK; /* (the guard refused a NULL work for n > 0) */
    memset(work, 0, sizeof(cd_real) * (size_t)s->p.n);
    cd__link_amounts(&s->l, s->p.c, work, dt);
    cd__apply_amounts(s, work, dt);
    return CD_OK;
}

/* ---- the rate operator, shared by the multi-stage and implicit methods ---- */

CD_FN int cd__fixed(const cd_particles *p, int i) { return p->role && p->role[i] == CD_FIXED; }
CD_FN cd_real cd__k_env(const cd_particles *p, int i) {
    return p->role && p->role[i] == CD_EXPOSED ? p->k_env[i] : 0;
}

/* rate[i] = dc_i/dt at the state y (0 for fixed particles); returns the
   amount per unit time leaving the sample (into fixed particles and to the
   environment) at y, and, if each is not NULL, adds scale times each
   particle's part of it to each[i]. */
CD_FN double cd__rate(const cd_system *s, const cd_real *y, cd_real *rate, cd_real *each, double scale) {
    const cd_particles *p = &s->p;
    double out = 0;
    int i;
    memset(rate, 0, sizeof(cd_real) * (size_t)p->n);
    cd__link_amounts(&s->l, y, rate, 1);
    for (i = 0; i < p->n; ++i) {
        cd_real k = cd__k_env(p, i), env = k > 0 ? k * (p->c_env[i] - y[i]) : 0;
        if (cd__fixed(p, i)) {
            out += rate[i];
            if (each) each[i] += (cd_real)(scale * rate[i]);
            rate[i] = 0;
            continue;
        }
        out -= env;
        if (each) each[i] -= (cd_real)(scale * env);
        rate[i] = (rate[i] + env) / cd__measure(p, i);
    }
    return out;
}

/* ---- RKL2: Runge-Kutta-Legendre super-time-stepping ------------------------
   Meyer, Balsara and Aslam, J. Comput. Phys. 257 (2014) 594, eqs. (16)-(18):
   s stages of the rate operator take one step of size dt, stable for
   dt <= dt_max (s^2 + s - 2)/4 (dt_max bounds the forward-Euler limit from
   below), second order in dt. The amount leaving (F) follows the same linear
   recurrence as the stages, so the budget closes to round-off. */

/* The fewest stages (>= 2) that make a step of dt stable. */
CD_FN int cd_rkl2_stages(double dt, double dt_max) {
    double need = dt_max > 0 ? 4 * dt / dt_max : HUGE_VAL;
    int st = (int)ceil((-1 + sqrt(9 + 4 * need)) / 2); /* s^2 + s - 2 >= need */
    if (!(need < 4.0e12)) return -1;
    while ((double)st * st + st - 2 < need) ++st;
    return st < 2 ? 2 : st;
}

CD_FN double cd__rkl2_b(int j) { return j < 2 ? 1.0 / 3 : (j * (double)j + j - 2) / (2.0 * j * (j + 1)); }

CD_FN int cd_step_rkl2(cd_system *s, cd_real dt, cd_real *work) {
    int n = s->p.n, st = cd__step_guard(s, dt, work), stages, j, i;
    cd_real *y0, *y1, *y2, *r0, *r, *e0 = NULL, *e1 = NULL, *e2 = NULL;
    double w1, f0, F1, F2, Fj, held0;
    if (st == CD_ERR_UNSTABLE) st = CD_OK; /* RKL2's own limit is checked below */
    if (st) return st;
    if (n == 0 || dt == 0) return CD_OK;
    stages = cd_rkl2_stages(dt, s->dt_max);
    if (stages < 0) return CD_ERR_UNSTABLE;
    y0 = work; y1 = work + n; y2 = work + 2 * n; r0 = work + 3 * n; r = work + 4 * n;
    w1 = 4.0 / ((double)stages * stages + stages - 2);
    held0 = CD__NARROW ? cd_held(s) : 0;
    if (s->p.released_each) { /* each particle's f0, F_{j-1}, F_{j-2}: F's recurrence, per particle */
        e0 = work + 5 * n; e1 = work + 6 * n; e2 = work + 7 * n;
        memset(e0, 0, sizeof(cd_real) * (size_t)n);
    }
    memcpy(y0, s->p.c, sizeof(cd_real) * (size_t)n);
    f0 = cd__rate(s, y0, r0, e0, 1);
    /* stage 1: y1 = y0 + mu~_1 dt M(y0) */
    for (i = 0; i < n; ++i) y1[i] = y0[i] + (cd_real)(cd__rkl2_b(1) * w1 * dt) * r0[i];
    F2 = 0; F1 = cd__rkl2_b(1) * w1 * dt * f0;
    if (e0) for (i = 0; i < n; ++i) { e1[i] = (cd_real)(cd__rkl2_b(1) * w1 * dt * e0[i]); e2[i] = 0; }
    memcpy(y2, y0, sizeof(cd_real) * (size_t)n); /* y_{j-2} for j = 2 */
    for (j = 2; j <= stages; ++j) {
        double b = cd__rkl2_b(j), b1 = cd__rkl2_b(j - 1), b2 = cd__rkl2_b(j - 2);
        double mu = (2.0 * j - 1) / j * b / b1, nu = -(j - 1.0) / j * b / b2;
        double mut = mu * w1, gat = -(1 - b1) * mut, f;
        cd_real *yj = y2; /* overwrites y_{j-2} */
        if (e0) {
            cd_real *t = e2; /* F_j = mu F_{j-1} + nu F_{j-2} + gat dt f0 + mut dt f(y_{j-1}) */
            for (i = 0; i < n; ++i) e2[i] = (cd_real)(mu * e1[i] + nu * e2[i] + gat * dt * e0[i]);
            e2 = e1; e1 = t;
        }
        f = cd__rate(s, y1, r, e1, mut * dt);
        for (i = 0; i < n; ++i)
            yj[i] = (cd_real)(mu * y1[i] + nu * y2[i] + (1 - mu - nu) * y0[i] + mut * dt * r[i] + gat * dt * r0[i]);
        Fj = mu * F1 + nu * F2 + mut * dt * f + gat * dt * f0;
        F2 = F1; F1 = Fj;
        y2 = y1; y1 = yj; /* now y1 = y_j, y2 = y_{j-1} */
    }
    for (i = 0; i < n; ++i) if (cd__finite(y1[i]) == 0) return CD_ERR_NON_FINITE;
    memcpy(s->p.c, y1, sizeof(cd_real) * (size_t)n);
    s->released += F1;
    if (CD__NARROW) s->rounding += cd_held(s) - held0 + F1; /* 0 but for the float stages' rounding */
    if (e0) for (i = 0; i < n; ++i) s->p.released_each[i] += e1[i];
    s->last_iterations = stages;
    return CD_OK;
}

/* ---- implicit theta steps: backward Euler (theta = 1), Crank-Nicolson (1/2) ----
   M (x - c) = dt [theta Q(x) + (1 - theta) Q(c)] for the non-fixed particles
   (Q the amount rate, fixed particles as Dirichlet values), i.e. the
   symmetric positive definite system (M + theta dt L) x = rhs, solved by
   conjugate gradients with a Jacobi preconditioner, matrix-free on the link
   list. The system is solved in scaled units (concentrations divided by their
   largest magnitude C, rows by the largest diagonal S) so that CG's dot
   products neither overflow nor underflow for concentrations up to 1e300 or
   measures from 1e-200 to 1e200. Work: x, r, z, p, q, diag (6 n reals).
   Nothing is written to c unless CG converges. */

/* out = (M + theta dt L) v / S for the non-fixed entries of v (the fixed
   entries of v must be 0; out is 0 there). */
CD_FN void cd__apply_implicit(const cd_system *s, const cd_real *v, cd_real *out, double tdt, double inv_s) {
    const cd_particles *p = &s->p;
    int i;
    memset(out, 0, sizeof(cd_real) * (size_t)p->n);
    cd__link_amounts(&s->l, v, out, 1); /* out = sum_j g (v_j - v_i) */
    for (i = 0; i < p->n; ++i)
        out[i] = cd__fixed(p, i) ? 0
                 : (cd_real)(inv_s * (cd__measure(p, i) * v[i] + tdt * (cd__k_env(p, i) * v[i] - out[i])));
}

CD_FN double cd__dot(const cd_real *a, const cd_real *b, int n) {
    double d = 0;
    int i;
    for (i = 0; i < n; ++i) d += (double)a[i] * b[i];
    return d;
}

/* The scaled amount rate leaving the sample at the scaled state y (link
   amounts already in q): into fixed particles and to the environment. */
CD_FN double cd__leaving(const cd_particles *p, const cd_real *y, const cd_real *q, double inv_c) {
    double f = 0;
    int i;
    for (i = 0; i < p->n; ++i) {
        cd_real k = cd__k_env(p, i);
        if (cd__fixed(p, i)) f += q[i];
        else if (k > 0) f += k * (y[i] - inv_c * p->c_env[i]);
    }
    return f;
}

/* Each particle's release over a theta step, dt (theta f_i(x) + (1 - theta)
   f_i(c)) in real units: x the new scaled state with its link amounts q,
   z and r scratch for the old state's (c is still the old state here). */
CD_FN void cd__released_each_theta(cd_system *s, const cd_real *x, const cd_real *q, cd_real *z,
                                   cd_real *r, double dt, double theta, double inv_c) {
    const cd_particles *p = &s->p;
    int i, n = p->n;
    for (i = 0; i < n; ++i) z[i] = (cd_real)(p->c[i] * inv_c);
    memset(r, 0, sizeof(cd_real) * (size_t)n);
    cd__link_amounts(&s->l, z, r, 1);
    for (i = 0; i < n; ++i) {
        cd_real k = cd__k_env(p, i);
        double f1, f0;
        if (cd__fixed(p, i)) { f1 = q[i]; f0 = r[i]; }
        else if (k > 0) { f1 = k * (x[i] - inv_c * p->c_env[i]); f0 = k * (z[i] - inv_c * p->c_env[i]); }
        else continue;
        p->released_each[i] += dt * (theta * f1 + (1 - theta) * f0) / inv_c;
    }
}

CD_FN int cd__step_theta(cd_system *s, cd_real dt, cd_real *work, double theta) {
    const cd_particles *p = &s->p;
    int n = p->n, i, k, it;
    cd_real *x = work, *r = work + n, *z = work + 2 * n, *d = work + 3 * n, *q = work + 4 * n, *diag = work + 5 * n;
    double f_old, f_new, rz, bnorm, rnorm, tdt = theta * dt, cmax = 0, smax = 0, inv_c, inv_s, held0, out;
    int st = cd__step_guard(s, dt, work);
    if (st == CD_ERR_UNSTABLE) st = CD_OK; /* implicit: any dt */
    if (st) return st;
    if (n == 0 || dt == 0 || !work) return CD_OK;
    /* the scales C (largest concentration) and S (largest diagonal) */
    memset(diag, 0, sizeof(cd_real) * (size_t)n);
    for (k = 0; k < s->l.n; ++k) {
        cd_real g = s->l.g ? s->l.g[k] : s->l.g_all;
        diag[s->l.i[k]] += g;
        diag[s->l.j[k]] += g;
    }
    for (i = 0; i < n; ++i) {
        cd_real k_env = cd__k_env(p, i);
        if (fabs((double)p->c[i]) > cmax) cmax = fabs((double)p->c[i]);
        if (k_env > 0 && fabs((double)p->c_env[i]) > cmax) cmax = fabs((double)p->c_env[i]);
        diag[i] = cd__fixed(p, i) ? 0 : (cd_real)(cd__measure(p, i) + tdt * (diag[i] + k_env));
        if (diag[i] > smax) smax = diag[i];
    }
    if (!cd__finite(cmax) || !cd__finite(smax)) return CD_ERR_NON_FINITE;
    inv_c = cmax > 0 ? 1 / cmax : 1;
    inv_s = smax > 0 ? 1 / smax : 1;
    for (i = 0; i < n; ++i) diag[i] = cd__fixed(p, i) ? 1 : (cd_real)(diag[i] * inv_s);
    /* scaled state; q = link amount rates at it; f_old = what leaves at it */
    for (i = 0; i < n; ++i) x[i] = (cd_real)(p->c[i] * inv_c);
    memset(q, 0, sizeof(cd_real) * (size_t)n);
    cd__link_amounts(&s->l, x, q, 1);
    f_old = cd__leaving(p, x, q, inv_c);
    /* rhs = (M x + (1 - theta) dt Q(x) + theta dt b) / S, b the Dirichlet and
       environment part of Q: the link amounts from the fixed values alone */
    for (i = 0; i < n; ++i) z[i] = cd__fixed(p, i) ? x[i] : 0;
    memset(r, 0, sizeof(cd_real) * (size_t)n);
    cd__link_amounts(&s->l, z, r, 1);
    for (i = 0; i < n; ++i) {
        cd_real m = cd__measure(p, i), k_env = cd__k_env(p, i);
        double env_c = k_env > 0 ? inv_c * p->c_env[i] : 0;
        double qi = q[i] + k_env * (env_c - x[i]), bi = r[i] + k_env * env_c;
        r[i] = cd__fixed(p, i) ? 0 : (cd_real)(inv_s * (m * x[i] + (1 - theta) * dt * qi + tdt * bi));
    }
    /* CG from the old state; the fixed entries of every CG vector stay 0 */
    for (i = 0; i < n; ++i) if (cd__fixed(p, i)) x[i] = 0;
    bnorm = sqrt(cd__dot(r, r, n));
    cd__apply_implicit(s, x, q, tdt, inv_s);
    for (i = 0; i < n; ++i) { r[i] -= q[i]; z[i] = r[i] / diag[i]; d[i] = z[i]; }
    rz = cd__dot(r, z, n);
    rnorm = sqrt(cd__dot(r, r, n));
    for (it = 0; it < s->cg_max_iter && rnorm > s->cg_tol * bnorm; ++it) {
        double alpha, rz_new;
        cd__apply_implicit(s, d, q, tdt, inv_s);
        alpha = rz / cd__dot(d, q, n);
        for (i = 0; i < n; ++i) { x[i] += (cd_real)(alpha * d[i]); r[i] -= (cd_real)(alpha * q[i]); z[i] = r[i] / diag[i]; }
        rz_new = cd__dot(r, z, n);
        for (i = 0; i < n; ++i) d[i] = (cd_real)(z[i] + rz_new / rz * d[i]);
        rz = rz_new;
        rnorm = sqrt(cd__dot(r, r, n));
    }
    s->last_iterations = it;
    if (!(rnorm <= s->cg_tol * bnorm)) return CD_ERR_NO_CONVERGENCE; /* (also when NaN) */
    for (i = 0; i < n; ++i) {
        if (cd__fixed(p, i)) x[i] = (cd_real)(p->c[i] * inv_c);
        if (!cd__finite(x[i])) return CD_ERR_NON_FINITE;
    }
    memset(q, 0, sizeof(cd_real) * (size_t)n);
    cd__link_amounts(&s->l, x, q, 1);
    f_new = cd__leaving(p, x, q, inv_c);
    if (p->released_each) cd__released_each_theta(s, x, q, z, r, dt, theta, inv_c);
    held0 = CD__NARROW ? cd_held(s) : 0;
    for (i = 0; i < n; ++i) if (!cd__fixed(p, i)) p->c[i] = (cd_real)(x[i] / inv_c);
    out = dt * (theta * f_new + (1 - theta) * f_old) / inv_c;
    s->released += out;
    if (CD__NARROW) s->rounding += cd_held(s) - held0 + out; /* float rounding and CG's residual */
    return CD_OK;
}

CD_FN int cd_step_backward_euler(cd_system *s, cd_real dt, cd_real *work) { return cd__step_theta(s, dt, work, 1.0); }
CD_FN int cd_step_crank_nicolson(cd_system *s, cd_real dt, cd_real *work) { return cd__step_theta(s, dt, work, 0.5); }

/* One step of the chosen method. work: cd_work_reals(method, n) reals. */
CD_FN int cd_step(cd_system *s, cd_method method, cd_real dt, cd_real *work) {
    switch (method) {
    case CD_EULER: return cd_step_euler(s, dt, work);
    case CD_RKL2: return cd_step_rkl2(s, dt, work);
    case CD_BACKWARD_EULER: return cd_step_backward_euler(s, dt, work);
    case CD_CRANK_NICOLSON: return cd_step_crank_nicolson(s, dt, work);
    default: return CD_ERR_BAD_METHOD;
    }
}

/* Advances by dt with the method: explicit Euler sub-cycles (the fewest equal
   steps <= dt_max), RKL2 takes one super-step (stages chosen for dt), the
   implicit methods one step. This is how a host runs diffusion inside a
   mechanical step (dt_mech > dt_max) or every k mechanical steps (dt = k
   dt_mech). On failure the state is as after the last successful sub-step. */
CD_FN int cd_advance(cd_system *s, cd_method method, cd_real dt, cd_real *work) {
    if (method == CD_EULER) {
        double n_sub;
        cd_real h;
        long k, n;
        int st = cd__step_guard(s, 0, work);
        if (st) return st;
        if (!(dt >= 0) || !cd__finite(dt)) return CD_ERR_INVALID_ARGUMENT;
        n_sub = ceil(dt / s->dt_max);
        if (!(n_sub < 1e15)) return CD_ERR_INVALID_ARGUMENT;
        n = (long)n_sub;
        h = n > 0 ? (cd_real)(dt / n) : 0;
        while (n > 0 && h > s->dt_max) h = (cd_real)(h - h * (sizeof(cd_real) < sizeof(double) ? FLT_EPSILON : DBL_EPSILON));
        for (k = 0; k < n; ++k)
            if ((st = cd_step_euler(s, h, work)) != CD_OK) return st;
        s->last_iterations = (int)(n < 2147483647L ? n : 2147483647L);
        return CD_OK;
    }
    return cd_step(s, method, dt, work);
}


/* ---- Crank: the plane sheet ----------------------------------------------- */

#define CD_PI 3.14159265358979323846

/* eq. 6 with the first nterms odd harmonics (2m+1, m = 0..nterms-1); tau = D t / l^2.
   NaN for tau < 0. */
CD_FN double cd_sheet_loss_terms(double tau, int nterms) {
    double sum = 0;
    int m;
    if (!(tau >= 0)) return NAN;
    for (m = nterms - 1; m >= 0; --m) { /* smallest terms first */
        double k = 2.0 * m + 1;
        sum += exp(-k * k * CD_PI * CD_PI * tau) / (k * k);
    }
    return 1 - 8 / (CD_PI * CD_PI) * sum;
}

/* Bound on what eq. 6 omits after nterms terms (valid for tau > 0). */
CD_FN double cd_sheet_loss_tail(double tau, int nterms) {
    double k = 2.0 * nterms + 1;
    double ratio = exp(-4 * k * CD_PI * CD_PI * tau);
    if (!(tau > 0)) return HUGE_VAL;
    return 8 / (CD_PI * CD_PI) * exp(-k * k * CD_PI * CD_PI * tau) / (k * k * (1 - ratio));
}

/* ierfc(x) = integral of erfc from x to infinity = e^{-x^2}/sqrt(pi) - x erfc(x). */
CD_FN double cd_ierfc(double x) {
    return exp(-x * x) / sqrt(CD_PI) - x * erfc(x);
}

/* Crank 4.20, the short-time form of eq. 6, with nterms image terms. */
CD_FN double cd_sheet_loss_short(double tau, int nterms) {
    double s = 0, r;
    int n;
    if (!(tau >= 0)) return NAN;
    if (tau == 0) return 0;
    r = sqrt(tau);
    for (n = nterms; n >= 1; --n) s += (n % 2 ? -1.0 : 1.0) * cd_ierfc(n / (2 * r));
    return 4 * r * (1 / sqrt(CD_PI) + 2 * s);
}

/* Below this tau the short-time series needs fewer terms than eq. 6. */
#define CD_SHEET_SHORT_TAU 0.05

/* M_t / M_inf to absolute accuracy tol (tol >= 1e-16 is meaningful). */
CD_FN double cd_sheet_loss(double tau, double tol) {
    int n;
    if (!(tau >= 0)) return NAN;
    if (tau == 0) return 0;
    if (!(tol > 0)) tol = 1e-16;
    if (tau < CD_SHEET_SHORT_TAU) {
        double r = sqrt(tau);
        for (n = 0; n < 1000; ++n) /* first omitted term 8 sqrt(tau) ierfc((n+1)/(2 sqrt tau)) */
            if (8 * r * cd_ierfc((n + 1) / (2 * r)) < tol) break;
        return cd_sheet_loss_short(tau, n);
    }
    for (n = 1; n < 100000; ++n)
        if (cd_sheet_loss_tail(tau, n) < tol) break;
    return cd_sheet_loss_terms(tau, n);
}

/* d(M_t/M_inf)/d tau from eq. 6 with nterms terms. */
CD_FN double cd__sheet_loss_rate(double tau, int nterms) {
    double sum = 0;
    int m;
    for (m = nterms - 1; m >= 0; --m) {
        double k = 2.0 * m + 1;
        sum += exp(-k * k * CD_PI * CD_PI * tau);
    }
    return 8 * sum;
}

/* eq. 7 with the power 9 (Crank 4.3): an approximation of the half time. */
CD_FN double cd_sheet_half_tau_closed(void) {
    double p = CD_PI * CD_PI / 16;
    return -log(p - pow(p, 9) / 9) / (CD_PI * CD_PI);
}

/* The exact half time: the root of eq. 6 = 1/2, tau_1/2 = D t_1/2 / l^2.
   Newton from the closed form; near tau = 0.049 twelve terms leave < 1e-30. */
CD_FN double cd_sheet_half_tau(void) {
    double tau = cd_sheet_half_tau_closed();
    int it;
    for (it = 0; it < 20; ++it) {
        double f = cd_sheet_loss_terms(tau, 12) - 0.5;
        double step = f / cd__sheet_loss_rate(tau, 12);
        tau -= step;
        if (fabs(step) < 1e-17 * tau) break;
    }
    return tau;
}

/* eq. 5 (corrected) at xi = x/l in [0,1], tau = D t / l^2, harmonics n = 1..nterms. */
CD_FN double cd_sheet_profile(double xi, double tau, double c0, double c1, double c2, int nterms) {
    double c = c1 + (c2 - c1) * xi;
    int n;
    if (!(tau >= 0)) return NAN;
    for (n = nterms; n >= 1; --n) {
        double odd = n % 2 ? 1.0 : 0.0, sign = n % 2 ? -1.0 : 1.0;
        double coef = 2 * (c2 * sign - c1) / (n * CD_PI) + odd * 4 * c0 / (n * CD_PI);
        c += coef * sin(n * CD_PI * xi) * exp(-(double)n * n * CD_PI * CD_PI * tau);
    }
    return c;
}

/* ---- Crank: the cylinder, and the Bessel functions it needs ------------------

   CRANK'S CYLINDER (plain double, independent of CD_REAL)
   Infinite cylinder 0 <= r < a, surface held at C1, C0 inside at t = 0,
   tau = D t / a^2, rho = r / a (Crank, The Mathematics of Diffusion, 2nd ed., 5.3.1);
   alpha_n = n-th positive root of J0 (cd_bessel_j0_zero):
     profile   C = C1 - 2 (C1-C0) sum_n e^{-alpha_n^2 tau} J0(alpha_n rho) / (alpha_n J1(alpha_n))
                                          (Crank 5.22, paper eq. 11, cd_cylinder_profile)
     loss      M_t/M_inf = 1 - sum_n (4/alpha_n^2) e^{-alpha_n^2 tau}   (Crank 5.52)
     short t   M_t/M_inf = sum_k 2 c_k tau^{(k+1)/2} / Gamma((k+3)/2)
                         = (4/sqrt(pi)) tau^{1/2} - tau - tau^{3/2}/(3 sqrt(pi)) - tau^2/8
                           - 5 tau^{5/2}/(24 sqrt(pi)) - 13 tau^3/(96) - ...   (5.23 extended)
               Derivation: the Laplace transform of M_t/M_inf is 2 I1(q)/(q^3 I0(q)),
               q = sqrt(p). r = I1/I0 obeys r' = 1 - r/q - r^2, so r ~ sum_k c_k q^{-k} with
               c_0 = 1, 2 c_m = (m-2) c_{m-1} - sum_{i=1}^{m-1} c_i c_{m-i}
               (c = 1, -1/2, -1/8, -1/8, -25/128, -13/32, ...); term by term inversion of
               p^{-(k+3)/2} gives t^{(k+1)/2}/Gamma((k+3)/2). Crank's three terms are k = 0..2.
               After K terms the error is O(tau^{(K+1)/2}) (the expansion is asymptotic,
               beyond it only e^{-1/tau}-small terms); every c_k (k >= 1) is negative and,
               measured against the Bessel series in 60-digit arithmetic for tau <= 0.01
               and K = 2..40, the error has the sign of the first omitted term and is
               1.0 to 1.8 times its size (1.8 at tau = 0.01). cd_cylinder_loss uses
               2 x the first omitted term as its error estimate.
     half time tau_1/2 = 0.0630... (root of 5.52 = 1/2, cd_cylinder_half_tau)
   Truncation of 5.52: the zeros satisfy alpha_n > (n - 1/4) pi for every n. Proof: with
   J0 = M cos(theta), Y0 = M sin(theta) the Wronskian gives M^2 theta' = 2/(pi x), and
   Nicholson's formula M^2 = (8/pi^2) int_0^inf K0(2x sinh t) dt becomes, with s = 2x sinh t,
   (pi x/2) M^2 = (4x/pi) int_0^inf K0(s) ds / sqrt(s^2 + 4x^2) < (2/pi) int_0^inf K0 = 1.
   So theta' > 1: theta(x) - x increases to its limit -pi/4, theta(x) < x - pi/4, and
   theta = (n - 1/2) pi at the n-th zero (theta(0+) = -pi/2), so alpha_n > (n - 1/4) pi.
   With beta(s) = (s - 1/4) pi, f(s) = 4 e^{-beta^2 tau} / beta^2 is decreasing and bounds
   the n-th term, so the terms after N sum to at most f(N+1) + int_{N+1}^inf f(s) ds, i.e.
   with b = (N + 3/4) pi (the bound for the root alpha_{N+1}),
       4 e^{-b^2 tau} / b^2 + (4/pi) int_b^inf e^{-tau beta^2} / beta^2 dbeta
         <= 4 e^{-b^2 tau} / b^2 + (4/pi) min(1/b, sqrt(pi/tau) erfc(b sqrt(tau)) / (2 b^2))
   (cd_cylinder_loss_tail; it underflows to 0 where it is below 1e-308). Splitting off
   f(N+1) keeps it tight at large tau too: against the omitted terms (GSL's roots),
   bound / omitted <= 2.2 for tau in [0, 3], N in [0, 1000].
   Which series where (cd_cylinder_loss(tau, tol)):
     tau <= CD_CYLINDER_SHORT_TAU = 0.01: the short-time series, with the fewest terms
       (<= 40) whose estimate 2 x first omitted term is below tol; 40 terms leave < 1e-25
       there; tol = 1e-16 takes 19 terms at tau = 0.01, 10 at 1e-3, 5 at 1e-6.
     tau > 0.01: 5.52 with the fewest terms whose tail bound is below tol (at most
       CD_CYLINDER_MAX_TERMS = 5000); tol = 1e-16 takes 18 terms at 0.01, 6 at 0.1, 3 at 1.
   Measured (tests/test_cylinder.c): cd_cylinder_loss(tau, tol) is within tol of 5.52 on
   GSL's roots for tau in [1e-8, 10] (6.8e-15 at tol 1e-14); it agrees to 1.2e-11 with a
   Richardson-extrapolated method-of-lines solution at tau = 0.01 .. 0.3, and the profile
   to 3.4e-11 at tau = 0.05; the 40-term short series and 5.52 agree to 2.1e-16 on
   [1e-6, 0.01]; Crank's three terms are off by 1.3e-9, 1.3e-7, 1.4e-5 at tau = 1e-4,
   1e-3, 1e-2. The profile at tau = 0 converges slowly (like 1/N): 5e-5 off C0 with
   20000 terms at rho in [0.1, 0.9].

   BESSEL FUNCTIONS J0, J1 (cd_bessel_j0, cd_bessel_j1, no GSL)
     |x| < 1        power series (terms decrease from the first: no cancellation);
     1 <= |x| < 17  Miller's backward recurrence J_{k-1} = (2k/x) J_k - J_{k+1} from
                    k = x + 40, normalised by 1 = J0 + 2 (J2 + J4 + ...);
     |x| >= 17      Hankel's expansion (DLMF 10.17.3) with cos, sin of x itself:
                    J0 = (P0 (cos x + sin x) - Q0 (sin x - cos x)) / sqrt(pi x),
                    J1 = (P1 (sin x - cos x) + Q1 (sin x + cos x)) / sqrt(pi x);
                    P, Q summed to the smallest term (its remainder is below the first
                    omitted term, 2e-16 at x = 17 and 3e-17 at x = 18).
   The switch at 17, measured against GSL (1e5 points per interval, max |diff| in units
   of sqrt(2/(pi x))): Miller 1.5e-15 to 1.8e-15 all over [12, 20]; Hankel 7e-15 on
   [15, 16], 1.8e-15 on [16, 17], 7e-16 on [17, 20].
   Measured (25000 random points, 40-digit mpmath reference): absolute error <= 2.9e-16
   on [0, 40], <= 5e-17 on [40, 3200]; relative error <= 1e-14 where |J| > 0.1 sqrt(2/(pi x))
   (only near the zeros is the error relative to |J| larger: it is absolute there).
   Against GSL on a 1e6 point grid of [0, 1000]: |diff| <= 4.4e-16 (tests/test_cylinder.c).
   Zeros of J0 (cd_bessel_j0_zero): McMahon's expansion (DLMF 10.21.19, four terms) then
   Newton (J0' = -J1) to |step| < 1e-15 x; measured relative error <= 1.1e-16 for
   n <= 1000 (mpmath; GSL's roots polished by a Newton step), and within 1.8e-15 (GSL's
   own error) of gsl_sf_bessel_zero_J0 for n <= 100000.
*/

/* ---- Bessel functions J0, J1 (no GSL) ---------------------------------------- */

/* Power series, |x| < 1: J0 = sum (-x^2/4)^k/(k!)^2, J1 = (x/2) sum (-x^2/4)^k/(k!(k+1)!). */
CD_FN void cd__bessel_series(double x, double *j0, double *j1) {
    double y = -x * x / 4, t0 = 1, s0 = 1, t1 = x / 2, s1 = x / 2;
    int k;
    for (k = 1; k < 30; ++k) {
        t0 *= y / ((double)k * k);
        t1 *= y / ((double)k * (k + 1));
        s0 += t0;
        s1 += t1;
        if (fabs(t0) < 1e-17 && fabs(t1) < 1e-17 * fabs(s1)) break;
    }
    *j0 = s0;
    *j1 = s1;
}

/* Miller's backward recurrence, 1 <= x < 17 (start at k = x + 40: the start's error
   is then at the rounding level up to x = 30). 2k/x is rounded per step: a single rounded 2/x
   would act as a coherent shift of x and triple the error. */
CD_FN void cd__bessel_miller(double x, double *j0, double *j1) {
    int k, n = 2 * (int)((x + 40) / 2);
    double jp = 0, j = 1e-30, sum = 0; /* j = J_k, jp = J_{k+1}, unnormalised */
    for (k = n; k >= 1; --k) {
        double jm = (2.0 * k / x) * j - jp;
        jp = j;
        j = jm;
        if (k % 2) sum += 2 * j; /* j is J_{k-1}, k-1 even */
        if (fabs(j) > 1e250) { j *= 1e-250; jp *= 1e-250; sum *= 1e-250; }
    }
    sum -= j; /* J0 was counted twice */
    *j0 = j / sum;
    *j1 = jp / sum;
}

/* Hankel's P and Q for mu = 4 nu^2, summed while the terms decrease, to 1e-17. */
CD_FN void cd__bessel_hankel(double x, double mu, double *p, double *q) {
    double t = 1, P = 1, Q = 0;
    int k;
    for (k = 1; k < 60; ++k) {
        double tn = t * (mu - (2.0 * k - 1) * (2.0 * k - 1)) / (8.0 * k * x);
        if (fabs(tn) >= fabs(t)) break;
        t = tn;
        if (k % 2) Q += k % 4 == 1 ? t : -t;
        else P += k % 4 == 0 ? t : -t;
        if (fabs(t) < 1e-17) break;
    }
    *p = P;
    *q = Q;
}

/* J0 and J1 of x >= 0 together. */
CD_FN void cd__bessel_j01(double x, double *j0, double *j1) {
    if (x < 1) cd__bessel_series(x, j0, j1);
    else if (x < 17) cd__bessel_miller(x, j0, j1);
    else if (x - x != 0) { /* +inf */
        *j0 = 0;
        *j1 = 0;
    } else {
        double p, q, c = cos(x), s = sin(x), r = 1 / sqrt(CD_PI * x);
        cd__bessel_hankel(x, 0, &p, &q);
        *j0 = (p * (c + s) - q * (s - c)) * r;
        cd__bessel_hankel(x, 4, &p, &q);
        *j1 = (p * (s - c) + q * (s + c)) * r;
    }
}

/* Bessel function J0(x), any real x (even); NaN for NaN. */
CD_FN double cd_bessel_j0(double x) {
    double j0, j1;
    if (x != x) return x;
    cd__bessel_j01(fabs(x), &j0, &j1);
    return j0;
}

/* Bessel function J1(x), any real x (odd); NaN for NaN. */
CD_FN double cd_bessel_j1(double x) {
    double j0, j1;
    if (x != x) return x;
    cd__bessel_j01(fabs(x), &j0, &j1);
    return x < 0 ? -j1 : j1;
}

/* The n-th positive root of J0 (n >= 1; NaN otherwise): McMahon's expansion in
   b = (n - 1/4) pi, j = b + 1/(8b) - 124/(3 (8b)^3) + 120928/(15 (8b)^5)
   - 401743168/(105 (8b)^7) (error 3e-3 at n = 1, 1e-12 at n = 10), then Newton. */
CD_FN double cd_bessel_j0_zero(int n) {
    double b, e, x;
    int it;
    if (n < 1) return NAN;
    b = (n - 0.25) * CD_PI;
    e = 1 / (8 * b);
    x = b + e * (1 + e * e * (-124.0 / 3 + e * e * (120928.0 / 15 - e * e * (401743168.0 / 105))));
    for (it = 0; it < 10; ++it) {
        double j0, j1, step;
        cd__bessel_j01(x, &j0, &j1);
        step = j0 / j1; /* Newton: x - J0/J0', J0' = -J1 */
        x += step;
        if (fabs(step) < 1e-15 * x) break;
    }
    return x;
}

/* The first n roots of J0 into alpha[0..n-1]. Returns CD_OK, or
   CD_ERR_INVALID_ARGUMENT for n < 0 or a NULL alpha with n > 0. */
CD_FN int cd_bessel_j0_zeros(int n, double *alpha) {
    int k;
    if (n < 0 || (n > 0 && !alpha)) return CD_ERR_INVALID_ARGUMENT;
    for (k = 0; k < n; ++k) alpha[k] = cd_bessel_j0_zero(k + 1);
    return CD_OK;
}

/* ---- Crank: the cylinder ------------------------------------------------------ */

/* Below this tau cd_cylinder_loss uses the short-time series. */
#define CD_CYLINDER_SHORT_TAU 0.01
/* The most terms cd_cylinder_loss_short uses. */
#define CD_CYLINDER_SHORT_MAX 40
/* The most terms of 5.52 cd_cylinder_loss uses. */
#define CD_CYLINDER_MAX_TERMS 5000

/* How many of the first nterms roots matter at tau: beyond n with
   ((n - 1/4) pi)^2 tau > 746, e^{-alpha_n^2 tau} is 0 in double. */
CD_FN int cd__cylinder_terms_used(double tau, int nterms) {
    double cut;
    if (!(tau > 0)) return nterms;
    cut = sqrt(746 / tau) / CD_PI + 1.25;
    return cut < nterms ? (int)cut : nterms;
}

/* Crank 5.52 with the first nterms roots, smallest terms first. NaN for tau < 0. */
CD_FN double cd_cylinder_loss_terms(double tau, int nterms) {
    double sum = 0;
    int n;
    if (!(tau >= 0)) return NAN;
    for (n = cd__cylinder_terms_used(tau, nterms); n >= 1; --n) {
        double a = cd_bessel_j0_zero(n);
        sum += 4 / (a * a) * exp(-a * a * tau);
    }
    return 1 - sum;
}

/* Upper bound on what 5.52 omits after nterms terms (derivation in the doc block):
   with b = (nterms + 3/4) pi, 4 e^{-b^2 tau}/b^2 + (4/pi) min(1/b, sqrt(pi/tau)
   erfc(b sqrt tau)/(2 b^2)); nterms < 0 counts as 0. NaN for tau < 0. */
CD_FN double cd_cylinder_loss_tail(double tau, int nterms) {
    double b, first, rest;
    if (!(tau >= 0)) return NAN;
    b = ((nterms > 0 ? nterms : 0) + 0.75) * CD_PI;
    first = 4 * exp(-b * b * tau) / (b * b);
    rest = 1 / b;
    if (tau > 0) {
        double e = sqrt(CD_PI / tau) * erfc(b * sqrt(tau)) / (2 * b * b);
        if (e < rest) rest = e;
    }
    return first + 4 / CD_PI * rest;
}

/* The terms 2 c_k tau^{(k+1)/2} / Gamma((k+3)/2), k = 0..n-1 (n <= CD_CYLINDER_SHORT_MAX + 1),
   of the short-time series; c_k from the Riccati recurrence of I1/I0 (doc block). */
CD_FN void cd__cylinder_short_terms(double tau, int n, double *term) {
    double c[CD_CYLINDER_SHORT_MAX + 1], g0 = sqrt(CD_PI) / 2, g1 = 1, r = sqrt(tau), pw = r;
    int k, i;
    for (k = 0; k < n; ++k) {
        double g;
        if (k == 0) c[0] = 1;
        else {
            double s = 0;
            for (i = 1; i < k; ++i) s += c[i] * c[k - i];
            c[k] = ((k - 2) * c[k - 1] - s) / 2;
        }
        if (k >= 2) { /* Gamma((k+3)/2) = ((k+1)/2) Gamma((k+1)/2) */
            double gn = g0 * (k + 1) / 2;
            g0 = g1;
            g1 = gn;
        }
        g = k == 0 ? g0 : g1;
        term[k] = 2 * c[k] * pw / g;
        pw *= r;
    }
}

/* The short-time series with nterms terms (0..CD_CYLINDER_SHORT_MAX; more are
   treated as CD_CYLINDER_SHORT_MAX): Crank 5.23 for nterms = 3. NaN for tau < 0. */
CD_FN double cd_cylinder_loss_short(double tau, int nterms) {
    double term[CD_CYLINDER_SHORT_MAX + 1], sum = 0;
    int k;
    if (!(tau >= 0)) return NAN;
    if (nterms > CD_CYLINDER_SHORT_MAX) nterms = CD_CYLINDER_SHORT_MAX;
    if (nterms < 1) return 0;
    cd__cylinder_short_terms(tau, nterms, term);
    for (k = nterms - 1; k >= 0; --k) sum += term[k];
    return sum;
}

/* M_t / M_inf to absolute accuracy tol (tol >= 1e-16 is meaningful; <= 0 means 1e-16).
   tau <= CD_CYLINDER_SHORT_TAU: the short-time series with the fewest terms whose
   error estimate (2 x the first omitted term) is below tol; above it (or if 40 terms
   do not suffice) 5.52 with the fewest terms whose tail bound is below tol, at most
   CD_CYLINDER_MAX_TERMS. NaN for tau < 0. */
CD_FN double cd_cylinder_loss(double tau, double tol) {
    int n;
    if (!(tau >= 0)) return NAN;
    if (tau == 0) return 0;
    if (!(tol > 0)) tol = 1e-16;
    if (tau <= CD_CYLINDER_SHORT_TAU) {
        double term[CD_CYLINDER_SHORT_MAX + 1];
        cd__cylinder_short_terms(tau, CD_CYLINDER_SHORT_MAX + 1, term);
        for (n = 1; n <= CD_CYLINDER_SHORT_MAX; ++n)
            if (2 * fabs(term[n]) < tol) return cd_cylinder_loss_short(tau, n);
    }
    for (n = 1; n < CD_CYLINDER_MAX_TERMS; ++n)
        if (cd_cylinder_loss_tail(tau, n) < tol) break;
    return cd_cylinder_loss_terms(tau, n);
}

/* Crank 5.22 at rho = r/a in [0,1], tau = D t / a^2, with the first nterms roots
   (at tau = 0 the series converges slowly, like 1/nterms, and not at rho = 1).
   NaN for tau < 0 or rho outside [0, 1]. */
CD_FN double cd_cylinder_profile(double rho, double tau, double c0, double c1, int nterms) {
    double sum = 0;
    int n;
    if (!(tau >= 0) || !(rho >= 0 && rho <= 1)) return NAN;
    for (n = cd__cylinder_terms_used(tau, nterms); n >= 1; --n) {
        double a = cd_bessel_j0_zero(n), j0, j1, jr, unused;
        cd__bessel_j01(a, &j0, &j1);
        cd__bessel_j01(a * rho, &jr, &unused);
        sum += exp(-a * a * tau) * jr / (a * j1);
    }
    return c1 - 2 * (c1 - c0) * sum;
}

/* The half time tau_1/2 = D t_1/2 / a^2: the root of 5.52 = 1/2, by Newton on
   20 terms (tail bound at tau = 0.063 below 1e-100) from tau = 0.063. */
CD_FN double cd_cylinder_half_tau(void) {
    double alpha[20], tau = 0.063;
    int it, n;
    cd_bessel_j0_zeros(20, alpha);
    for (it = 0; it < 20; ++it) {
        double f = 0, rate = 0, step;
        for (n = 19; n >= 0; --n) {
            double e = exp(-alpha[n] * alpha[n] * tau);
            f += 4 / (alpha[n] * alpha[n]) * e;
            rate += 4 * e;
        }
        step = (1 - f - 0.5) / rate; /* d(loss)/d tau = sum 4 e^{-alpha^2 tau} */
        tau -= step;
        if (fabs(step) < 1e-17 * tau) break;
    }
    return tau;
}

#endif /* COALDIFF_H */

/* MIT License

   Copyright (c) 2026 the coaldiff authors

   Permission is hereby granted, free of charge, to any person obtaining a copy
   of this software and associated documentation files (the "Software"), to deal
   in the Software without restriction, including without limitation the rights
   to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
   copies of the Software, and to permit persons to whom the Software is
   furnished to do so, subject to the following conditions:

   The above copyright notice and this permission notice shall be included in
   all copies or substantial portions of the Software.

   THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
   IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
   FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
   AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
   LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
   OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
   SOFTWARE.
*/
