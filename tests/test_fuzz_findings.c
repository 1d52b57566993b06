/* test_fuzz_findings.c - OPEN FINDINGS of tests/fuzz_api.c, one reproducer each.
 *
 *   NOT PART OF `make test`: every group here fails on the present headers (each is a
 *   fault in a header, reported for its owner to fix). Run with `make fuzz-findings`.
 *   When a fault is fixed, its group passes: move it into the header's own test file
 *   (and its FZ_KNOWN in tests/fuzz_api.c becomes an FZ_ASSERT).
 *
 * Each reproducer is the minimised call sequence of a fuzzer input (the inputs replay
 * with `build/fuzz_api tests/fuzz_api_cases/FILE`, FUZZ_API_STRICT=1 to abort on it):
 *   F1  dem_random_pack returns DEM_ERR_BLOW_UP ("never expected") for one disk, and
 *       for some sets of equal radii
 *   F2  the profiles return NaN (sheet) or +-inf (cylinder, sphere) for finite
 *       concentrations near DBL_MAX whose profile is finite
 *   F3  cd_sphere_loss_short(inf, n) is NaN (documented: NaN only for tau < 0)
 *   F4  dem_critical_dt returns DEM_OK with *dt = 0 (m / k underflows); dem_step then
 *       refuses every step as "above dem_critical_dt"
 *   F5  a step of length 0 returns CD_OK on a NaN concentration (cd_step with CD_RKL2,
 *       cd_advance with CD_EULER or CD_RKL2, cd_advance(CD_EULER) when dt_max is
 *       HUGE_VAL), while cd_step with CD_EULER or an implicit method refuses it
 *   F6  cd_cells_compute never returns when the box's volume underflows to 0
 *   F7  cd_cells_cell returns CD_OK with an infinite measure where cd_cells_compute
 *       refuses the same cell (CD_ERR_NON_FINITE)
 *   F8  cd_cells_compute returns CD_OK with infinite boundary faces of a finite box
 *   F9  cd_cells_boundary returns CD_OK with c_env = -inf (k_b plane_c overflows)
 *   F10 cd_cells_pairs never returns for rc <= 1e-323
 * Hangs are run in a child process with a 10 s alarm. */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "coaldiff.h"
#include "dem.h"

/* runs f in a child with an alarm: 1 when it returned, 0 when it hung or crashed */
static int returns_within(void (*f)(void), unsigned seconds) {
    int status = 0;
    pid_t pid;
    fflush(stdout);
    pid = fork();
    if (pid < 0) return 0;
    if (pid == 0) {
        alarm(seconds);
        f();
        _exit(0);
    }
    if (waitpid(pid, &status, 0) != pid) return 0;
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

/* F1 ------------------------------------------------------------------------------- */
static int pack(int n, double r_min, double r_max, unsigned long long seed) {
    dem_pack_spec sp = dem_default_pack_spec();
    double box[4];
    double *x = (double *)malloc(sizeof(double) * (size_t)n), *y = (double *)malloc(sizeof(double) * (size_t)n);
    double *r = (double *)malloc(sizeof(double) * (size_t)n);
    size_t b = dem_pack_work_bytes(n);
    void *w = malloc(b);
    int st;
    sp.n = n; sp.r_min = r_min; sp.r_max = r_max; sp.seed = seed;
    st = x && y && r && w ? dem_random_pack(&sp, x, y, r, w, b, box) : -100;
    free(x); free(y); free(r); free(w);
    return st;
}
static void f1_random_pack(void) {
    int st = pack(1, 1, 1, 0);
    CHECK(st == DEM_OK, "F1: dem_random_pack(n = 1, r = 1, seed 0): %s", dem_status_message(st));
    st = pack(1, 0.5, 1, 1);
    CHECK(st == DEM_OK, "F1: dem_random_pack(n = 1, r in [0.5, 1], seed 1): %s", dem_status_message(st));
    st = pack(4, 1, 1, 0);
    CHECK(st == DEM_OK, "F1: dem_random_pack(n = 4, r = 1, seed 0): %s", dem_status_message(st));
    st = pack(20, 1, 1, 1);
    CHECK(st == DEM_OK, "F1: dem_random_pack(n = 20, r = 1, seed 1): %s", dem_status_message(st));
}

/* F2 ------------------------------------------------------------------------------- */
static void f2_profiles(void) {
    /* c0 = 1e308 inside, 0 at both faces: the profile lies in [0, 1e308] */
    double v = cd_sheet_profile(0.5, 0.01, 1e308, 0, 0, 20);
    CHECK(v == v && v >= 0 && v <= 1e308, "F2: cd_sheet_profile(0.5, 0.01, C0 1e308, 0, 0, 20) = %g", v);
    v = cd_sheet_profile(0.5, 0.01, 0, 0, 1e308, 20);
    CHECK(v == v && v >= 0 && v <= 1e308, "F2: cd_sheet_profile(0.5, 0.01, 0, 0, C2 1e308, 20) = %g", v);
    /* between C1 = -DBL_MAX/2 and C0 = DBL_MAX/2: finite */
    v = cd_cylinder_profile(0.5, 0.01, DBL_MAX / 2, -DBL_MAX / 2, 20);
    CHECK(fabs(v) <= DBL_MAX / 2, "F2: cd_cylinder_profile(0.5, 0.01, DBL_MAX/2, -DBL_MAX/2, 20) = %g", v);
    v = cd_sphere_profile(0.5, 0.01, 1e308, -1e308, 20);
    CHECK(fabs(v) <= 1e308, "F2: cd_sphere_profile(0.5, 0.01, 1e308, -1e308, 20) = %g", v);
}

/* F3 ------------------------------------------------------------------------------- */
static void f3_sphere_short(void) {
    double v = cd_sphere_loss_short(HUGE_VAL, 3);
    CHECK(v == v, "F3: cd_sphere_loss_short(inf, 3) = %g (sheet and cylinder give 1 at tau = inf: %g, %g)", v,
          cd_sheet_loss_short(HUGE_VAL, 3), cd_cylinder_loss_short(HUGE_VAL, 3));
}

/* F4 ------------------------------------------------------------------------------- */
static void f4_critical_dt(void) {
    double x[1] = {0}, y[1] = {0}, vx[1] = {0}, vy[1] = {0}, th[1] = {0}, om[1] = {0}, fx[1], fy[1], tq[1];
    double r[1] = {1}, m[1] = {4.9406564584124654e-324}, in[1] = {0.5}, dt = -1;
    int ci[4], cj[4], cb[4];
    double ut[4];
    dem_system s = dem_default_system();
    int st, st2 = 0;
    s.p.n = 1; s.p.x = x; s.p.y = y; s.p.vx = vx; s.p.vy = vy; s.p.theta = th; s.p.omega = om;
    s.p.fx = fx; s.p.fy = fy; s.p.torque = tq; s.p.radius = r; s.p.mass = m; s.p.inertia = in;
    s.c.cap = 4; s.c.i = ci; s.c.j = cj; s.c.bond = cb; s.c.ut = ut;
    s.prm.contact_kn = 1e4; /* m / k underflows to 0 */
    s.work_bytes = dem_work_bytes(&s);
    s.work = malloc(s.work_bytes);
    st = dem_critical_dt(&s, &dt);
    if (dem_prepare(&s) == DEM_OK) st2 = dem_step(&s, 1e-300);
    CHECK(!(st == DEM_OK && dt == 0),
          "F4: dem_critical_dt of a disk of mass 5e-324, kn 1e4: %s, dt %g (then dem_step(1e-300): %s)",
          dem_status_message(st), dt, dem_status_message(st2));
    free(s.work);
}

/* F5 ------------------------------------------------------------------------------- */
static void f5_zero_step(void) {
    cd_real c[2] = {NAN, 1};
    int li[1] = {0}, lj[1] = {1}, m;
    cd_system s = cd_default_system();
    s.p.n = 2; s.p.c = c;
    s.l.n = 1; s.l.i = li; s.l.j = lj;
    s.work_bytes = cd_work_bytes(&s, CD_RKL2);
    s.work = malloc(s.work_bytes);
    if (cd_prepare(&s) != CD_OK) { CHECK(0, "F5: cd_prepare"); return; }
    CHECK(cd_step(&s, CD_EULER, 0) == CD_ERR_NON_FINITE, "F5: cd_step(CD_EULER, 0) on c = NaN refuses it");
    for (m = 1; m < 4; ++m) {
        int st = cd_step(&s, (cd_method)m, 0);
        CHECK(st != CD_OK, "F5: cd_step(method %d, dt 0) on c = NaN: %s", m, cd_status_message(st));
    }
    for (m = 0; m < 4; ++m) {
        int st = cd_advance(&s, (cd_method)m, 0);
        CHECK(st != CD_OK, "F5: cd_advance(method %d, dt 0) on c = NaN: %s", m, cd_status_message(st));
    }
    /* no link: dt_max = HUGE_VAL, cd_advance(CD_EULER) takes no sub-step */
    s.p.n = 1; s.l.n = 0;
    if (cd_prepare(&s) == CD_OK) {
        int st = cd_advance(&s, CD_EULER, 0.5);
        CHECK(st != CD_OK, "F5: no link (dt_max %g): cd_advance(CD_EULER, 0.5) on c = NaN: %s", s.dt_max,
              cd_status_message(st));
        for (m = 1; m < 4; ++m) {
            st = cd_step(&s, (cd_method)m, 0);
            CHECK(st != CD_OK, "F5: no link: cd_step(method %d, dt 0) on c = NaN: %s", m, cd_status_message(st));
        }
    }
    free(s.work);
}

/* F6 ------------------------------------------------------------------------------- */
static void f6_run(void) {
    double x[1] = {0}, y[1] = {0}, meas[1];
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    size_t wb;
    void *w;
    long where;
    s.dim = 2; s.n = 1; s.x = x; s.y = y; s.hi[0] = 1e-200; s.hi[1] = 1e-200;
    o.measure = meas;
    wb = cd_cells_work_bytes(&s, &o);
    w = malloc(wb);
    (void)cd_cells_compute(&s, &o, w, wb, &where);
    free(w);
}
static void f6_cells_tiny_box(void) {
    CHECK(returns_within(f6_run, 10), "F6: cd_cells_compute on the box [0, 1e-200]^2 returns (it loops in "
                                      "cd__cells_visit_order: w = 0, w *= 1.25)");
}

/* F7 ------------------------------------------------------------------------------- */
static void f7_cell_infinite(void) {
    double x[1] = {1}, y[1] = {1}, meas[1], measure = -1, bff[4], bfh[4];
    int bfp[4], bfl[4];
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    cd_cells_face faces[8];
    size_t wb;
    void *w;
    long where;
    int nf = 0, st1, st2;
    s.dim = 2; s.n = 1; s.x = x; s.y = y; s.hi[0] = 1e200; s.hi[1] = 1e200;
    o.measure = meas;
    o.bf_cap = 4; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
    wb = cd_cells_work_bytes(&s, &o);
    w = malloc(wb);
    st1 = cd_cells_compute(&s, &o, w, wb, &where);
    st2 = cd_cells_cell(&s, 0, faces, 8, &nf, &measure, w, wb, &where);
    CHECK(st2 != CD_OK || (measure == measure && measure < HUGE_VAL),
          "F7: box [0, 1e200]^2: cd_cells_compute %s; cd_cells_cell %s with measure %g", cd_status_message(st1),
          cd_status_message(st2), measure);
    free(w);
}

/* F8 ------------------------------------------------------------------------------- */
static void f8_boundary_faces(void) {
    double x[1] = {2.6144405997693192}, y[1] = {2.6144405997693192}, z[1] = {4.6936543113468776};
    double r[1] = {1.4105328719723182}, meas[1], bff[6], bfh[6];
    int bfp[6], bfl[6], st, k, finite = 1;
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    size_t wb;
    void *w;
    long where;
    s.dim = 3; s.n = 1; s.x = x; s.y = y; s.z = z; s.r = r;
    s.hi[0] = 5.37647; s.hi[1] = 4.44172e291; s.hi[2] = 5.37647;
    o.measure = meas;
    o.bf_cap = 6; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
    wb = cd_cells_work_bytes(&s, &o);
    w = malloc(wb);
    st = cd_cells_compute(&s, &o, w, wb, &where);
    for (k = 0; st == CD_OK && k < o.n_bfaces; ++k) finite = finite && bff[k] < HUGE_VAL;
    CHECK(st != CD_OK || finite, "F8: box 5.4 x 4.4e291 x 5.4, one sphere: %s, boundary face 0: %g (exact %g)",
          cd_status_message(st), bff[0], 4.44172e291 * 5.37647);
    free(w);
}

/* F9 ------------------------------------------------------------------------------- */
static void f9_boundary_overflow(void) {
    double x[1] = {0.5}, y[1] = {0.5}, meas[1], bff[4], bfh[4], ke[1] = {-1}, ce[1] = {-1};
    double plane_c[4] = {-DBL_MAX, -DBL_MAX, 0, 0};
    int bfp[4], bfl[4], st;
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    size_t wb;
    void *w;
    long where;
    s.dim = 2; s.n = 1; s.x = x; s.y = y;
    o.measure = meas;
    o.bf_cap = 4; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
    wb = cd_cells_work_bytes(&s, &o);
    w = malloc(wb);
    st = cd_cells_compute(&s, &o, w, wb, &where);
    if (st == CD_OK) st = cd_cells_boundary(&s, &o, 1.0, plane_c, ke, ce, &where);
    CHECK(st != CD_OK || (ce[0] == ce[0] && fabs(ce[0]) < HUGE_VAL),
          "F9: cd_cells_boundary with plane_c = -DBL_MAX on two faces: %s, k_env %g, c_env %g", cd_status_message(st),
          ke[0], ce[0]);
    free(w);
}

/* F10 ------------------------------------------------------------------------------ */
static void f10_run(void) {
    double x[2] = {0, 1}, y[2] = {0, 1};
    int pi[1], pj[1], np = -1;
    size_t wb = cd_cells_pairs_work_bytes(2);
    void *w = malloc(wb);
    (void)cd_cells_pairs(2, 2, x, y, NULL, 1e-323, 1, pi, pj, &np, w, wb);
    free(w);
}
static void f10_pairs_tiny_rc(void) {
    CHECK(returns_within(f10_run, 10), "F10: cd_cells_pairs with rc = 1e-323 returns (cell *= 1.25 stays at a "
                                       "denormal)");
}

int main(void) {
    printf("test_fuzz_findings: OPEN FINDINGS, expected to fail until the headers are fixed\n");
    RUN(f1_random_pack);
    RUN(f2_profiles);
    RUN(f3_sphere_short);
    RUN(f4_critical_dt);
    RUN(f5_zero_step);
    RUN(f6_cells_tiny_box);
    RUN(f7_cell_infinite);
    RUN(f8_boundary_faces);
    RUN(f9_boundary_overflow);
    RUN(f10_pairs_tiny_rc);
    return check_summary();
}
