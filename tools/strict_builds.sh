#!/bin/sh
# tools/strict_builds.sh - the headers in a host with strict warnings (PATTERN section 8,
# issue 10 "Install and host builds"), in the manner of sokol's tests/compile and
# HandmadeMath's multi-standard builds. Run from anywhere: sh tools/strict_builds.sh
#
# Translation units:
#   coaldiff.h, dem.h, lbm.h   each header alone
#   all three                  one unit including the three headers
#   every call                 one unit calling every public function of the three
#                              (written below; the script first checks that each
#                              function the headers declare at line start as
#                              CD_FN / DEM_FN / LBM_FN is called in it), so that the
#                              warnings that need a function's body to be used
#                              (inlining at -O2: -Wmaybe-uninitialized, array and
#                              string bounds, conversions in the inlined paths) are
#                              seen too; it is also linked and run
# each compiled at -O2 with the real types double and float (CD_REAL, DEM_REAL,
# LBM_REAL all set) as
#   C99    gcc, clang:        -std=c99 $W -Wstrict-prototypes
#   C++    g++, clang++:      -std=c++11, c++17, c++20 $W
#   W = -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wdouble-promotion -Wcast-qual -Werror
# A compiler that is not installed is reported as missing and counts as a failure
# (STRICT_ALLOW_MISSING=1 skips it instead). Prints one line per failing build with
# its diagnostics, the matrix, and as the last line "N passed, N failed"; exits
# non-zero when any build failed.
set -u
cd "$(dirname "$0")/.." || exit 1
W="-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wdouble-promotion -Wcast-qual -Werror"
tmp=$(mktemp -d) || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM

for h in coaldiff.h dem.h lbm.h; do
  printf '#include "%s"\nint main(void) { return 0; }\n' "$h" > "$tmp/alone_${h%.h}.c"
done
printf '#include "coaldiff.h"\n#include "dem.h"\n#include "lbm.h"\nint main(void) { return 0; }\n' > "$tmp/all_three.c"

cat > "$tmp/every_call.c" <<'EOF'
/* Calls every public function of coaldiff.h, dem.h and lbm.h on small valid inputs
   (and a few invalid ones); written by tools/strict_builds.sh. C99 and C++. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coaldiff.h"
#include "dem.h"
#include "lbm.h"

static double sink;
static long isink;
static void use(double v) { sink += v == v ? v : 0; }
static void usei(long v) { isink += v; }

static void diffusion(void) {
    cd_real c[3] = {1, 0, 0}, m[3] = {1, 1, 1}, kenv[3] = {0, 0, 0}, cenv[3] = {0, 0, 0}, ks[3] = {0, 0, 0};
    cd_real g[2] = {1, 1};
    unsigned char role[3] = {CD_FREE, CD_FREE, CD_FREE};
    int li[2] = {0, 1}, lj[2] = {1, 2}, open_links[1] = {1}, opened = 0, k;
    long where = -1;
    double dt = 0, rel[3] = {0, 0, 0};
    size_t bytes = 0;
    cd_system s = cd_default_system();
    cd_exposure e = cd_default_exposure();
    cd_stats st;
    s.p.n = 3; s.p.c = c; s.p.measure = m; s.p.role = role; s.p.k_env = kenv; s.p.c_env = cenv;
    s.p.released_each = rel;
    s.l.n = 2; s.l.i = li; s.l.j = lj; s.l.g = g;
    for (k = 0; k < 4; ++k) {
        size_t b = cd_work_bytes(&s, (cd_method)k);
        if (b > bytes) bytes = b;
    }
    s.work = malloc(bytes);
    s.work_bytes = bytes;
    if (!s.work) return;
    usei(cd_check(&s, &where));
    usei(cd_prepare(&s));
    usei(cd_stable_dt(&s, &dt));
    e.k_surface = ks; e.open_all = 1; e.k_env = kenv; e.role = role; e.g = g;
    usei(cd_surface_from_coordination(&s, 2, 1.0, ks));
    usei(cd_expose_surface(&s, &e));
    usei(cd_prepare(&s));
    usei(cd_step_euler(&s, 0.5 * s.dt_max));
    usei(cd_step_rkl2(&s, 2 * s.dt_max));
    usei(cd_step_backward_euler(&s, 10 * s.dt_max));
    usei(cd_step_crank_nicolson(&s, s.dt_max));
    for (k = 0; k < 4; ++k) {
        usei(cd_step(&s, (cd_method)k, 0.5 * s.dt_max));
        usei(cd_advance(&s, (cd_method)k, 3 * s.dt_max));
    }
    usei(cd_rkl2_stages(10.0, 1.0));
    usei(cd_open_links(&s, &e, open_links, 1, &opened));
    if (cd_get_stats(&s, &st) == CD_OK) use(st.total);
    use((double)strlen(cd_status_message(CD_ERR_WORK_SIZE)));
    free(s.work);
}

static void cells(void) {
    cd_real x[4] = {1, 3, 1, 3}, y[4] = {1, 1, 3, 3}, r[4] = {1, 1, 1, 1}, meas[4], face[8], g[8];
    cd_real bff[16], bfh[16], ke[4], ce[4];
    int pi[8], pj[8], np = 0, bfp[16], bfl[16], nf = 0;
    double plane_c[4] = {1, 0, 0.5, 0.5}, measure = 0, ki = 0, kj = 0;
    long where = -1;
    size_t pb = cd_cells_pairs_work_bytes(4), wb;
    void *pw = malloc(pb), *w;
    cd_cells_spec s = cd_default_cells_spec();
    cd_cells_out o = cd_default_cells_out();
    cd_cells_face faces[16];
    if (!pw) return;
    usei(cd_cells_pairs(2, 4, x, y, NULL, 6.0, 8, pi, pj, &np, pw, pb));
    free(pw);
    s.dim = 2; s.n = 4; s.x = x; s.y = y; s.r = r;
    s.npairs = np; s.pi = pi; s.pj = pj; s.rc = 6.0;
    s.hi[0] = 4; s.hi[1] = 4;
    o.measure = meas; o.face = face;
    o.bf_cap = 16; o.bf_particle = bfp; o.bf_plane = bfl; o.bf_face = bff; o.bf_h = bfh;
    wb = cd_cells_work_bytes(&s, &o);
    w = malloc(wb);
    if (!w) return;
    usei(cd_cells_compute(&s, &o, w, wb, &where));
    usei(cd_cells_cell(&s, 0, faces, 16, &nf, &measure, w, wb, &where));
    usei(cd_cells_links(&s, &o, 1.0, g));
    usei(cd_cells_boundary(&s, &o, 1.0, plane_c, ke, ce, &where));
    usei(cd_cells_opening(&s, &o, 0, 1.0, &ki, &kj));
    use(measure + ki + kj);
    free(w);
}

static void analytic(void) {
    double alpha[5];
    use(cd_sheet_loss(0.05, 1e-12));
    use(cd_sheet_loss_terms(0.05, 10));
    use(cd_sheet_loss_tail(0.05, 10));
    use(cd_sheet_loss_short(0.005, 3));
    use(cd_ierfc(0.5));
    use(cd_sheet_profile(0.3, 0.05, 1, 0, 0, 20));
    use(cd_sheet_half_tau());
    use(cd_sheet_half_tau_closed());
    use(cd_cylinder_loss(0.05, 1e-12));
    use(cd_cylinder_loss_terms(0.05, 10));
    use(cd_cylinder_loss_tail(0.05, 10));
    use(cd_cylinder_loss_short(0.005, 3));
    use(cd_cylinder_profile(0.3, 0.05, 1, 0, 20));
    use(cd_cylinder_half_tau());
    use(cd_bessel_j0(2.5));
    use(cd_bessel_j1(2.5));
    use(cd_bessel_j0_zero(3));
    usei(cd_bessel_j0_zeros(5, alpha));
    use(alpha[4]);
    use(cd_sphere_loss(0.05, 1e-12));
    use(cd_sphere_loss_terms(0.05, 10));
    use(cd_sphere_loss_tail(0.05, 10));
    use(cd_sphere_loss_short(0.005, 3));
    use(cd_sphere_loss_short_tail(0.005, 3));
    use(cd_sphere_profile(0.3, 0.05, 1, 0, 20));
    use(cd_sphere_half_tau());
}

#define NEW(n, type) ((type *)calloc((size_t)(n), sizeof(type)))

static void mechanics(void) {
    dem_hex h = dem_default_hex();
    dem_disc dd = dem_default_disc();
    dem_pack_spec sp = dem_default_pack_spec();
    dem_system s = dem_default_system();
    dem_stats st;
    dem_bond_state bs;
    dem_real wpx[2] = {0, 0}, wpy[2] = {0, 0}, wnx[2] = {0, 0}, wny[2] = {1, -1};
    dem_real wvx[2] = {0, 0}, wvy[2] = {(dem_real)0.05, (dem_real)-0.05}, wfx[2], wfy[2];
    dem_real *px, *py, *pr, *r, *m, *in;
    unsigned char *lost;
    double dt = 0, box[4];
    long where = -1;
    int n = 0, nl = 0, i, k, *li, *lj, *dli, *dlj;
    void *pw;
    h.rows = 3; h.cols = 3;
    usei(dem_hex_counts(&h, &n, &nl));
    use((double)dem_hex_cell_area(1) + (double)dem_hex_row_spacing(1) + (double)dem_hex_width(&h));
    s.p.n = n; s.b.n = nl; s.w.n = 2; s.c.cap = 4 * n + 64;
    s.p.x = NEW(n, dem_real); s.p.y = NEW(n, dem_real); s.p.vx = NEW(n, dem_real); s.p.vy = NEW(n, dem_real);
    s.p.theta = NEW(n, dem_real); s.p.omega = NEW(n, dem_real); s.p.fx = NEW(n, dem_real);
    s.p.fy = NEW(n, dem_real); s.p.torque = NEW(n, dem_real);
    r = NEW(n, dem_real); m = NEW(n, dem_real); in = NEW(n, dem_real);
    if (!r || !m || !in) return;
    for (i = 0; i < n; ++i) {
        r[i] = 1;
        m[i] = (dem_real)3.14159265358979;
        in[i] = dem_disk_inertia(m[i], r[i]);
    }
    s.p.radius = r; s.p.mass = m; s.p.inertia = in;
    s.b.i = li = NEW(nl, int); s.b.j = lj = NEW(nl, int); s.b.rest = NEW(nl, dem_real);
    s.b.ai = NEW(nl, dem_real); s.b.aj = NEW(nl, dem_real); s.b.broken = NEW(nl, unsigned char);
    s.w.px = wpx; s.w.py = wpy; s.w.nx = wnx; s.w.ny = wny; s.w.vx = wvx; s.w.vy = wvy; s.w.fx = wfx; s.w.fy = wfy;
    s.c.i = NEW(s.c.cap, int); s.c.j = NEW(s.c.cap, int); s.c.bond = NEW(s.c.cap, int); s.c.ut = NEW(s.c.cap, dem_real);
    s.work_bytes = dem_work_bytes(&s);
    s.work = malloc(s.work_bytes);
    if (!s.p.x || !li || !lj || !s.work) return;
    usei(dem_hex_build(&h, s.p.x, s.p.y, NULL, n, li, lj, nl));
    for (i = 0; i < n; ++i)
        if (s.p.y[i] + 1 > wpy[1]) wpy[1] = s.p.y[i] + 1;
    s.prm = dem_default_params();
    s.prm.bond_kn = 1e4; s.prm.bond_ks = 2e3; s.prm.bond_kb = 2e3;
    s.prm.bond_tensile_strength = 60; s.prm.bond_shear_strength = 70;
    s.prm.contact_kn = 1e4; s.prm.contact_kt = 2.5e3; s.prm.restitution = 0.5;
    s.prm.local_damping = 0.7; s.prm.skin = 0.2;
    usei(dem_check_unbonded(&s, &where));
    usei(dem_bonds_init(&s));
    usei(dem_check(&s, &where));
    usei(dem_critical_dt(&s, &dt));
    usei(dem_prepare(&s));
    for (k = 0; k < 10; ++k) usei(dem_step(&s, 0.15 * dt));
    if (dem_get_stats(&s, &st) == DEM_OK) use(st.total);
    if (dem_bond_state_of(&s, 0, &bs) == DEM_OK) use(bs.sigma);
    {   /* the state a checkpoint saves, restored in place of dem_prepare */
        size_t sb = dem_state_bytes(&s);
        void *sv = malloc(sb ? sb : 1);
        if (sv && dem_state_save(&s, sv, sb) == DEM_OK) usei(dem_state_load(&s, sv, sb));
        free(sv);
    }
    {   /* the system as the one sub-domain of a run: the step in three parts, a migration */
        double v[DEM_STEP_VALUES] = {0, 0, 0, 0, 0, 0, 0, 0}, dbox[5];
        dem_real *track = NEW(3 * nl, dem_real);
        usei(dem_domain_box(&s, dbox));
        s.dom.n_total = n;
        for (k = 0; k < 5; ++k) s.dom.box[k] = dbox[k];
        usei(dem_prepare(&s));
        for (k = 0; k < 3; ++k) {
            usei(dem_step_begin(&s, 0.15 * dt, v));
            usei(dem_rebuild_due(&s, v));
            usei(dem_step_move(&s, 0.15 * dt, v));
            usei(dem_step_end(&s, 0.15 * dt));
        }
        for (i = 0; track && i < nl; ++i) usei(dem_bond_track(&s, i, track + 3 * i));
        usei(dem_step_begin(&s, 0.15 * dt, v));
        if (track) usei(dem_domain_adopt(&s, track));
        usei(dem_step_move(&s, 0.15 * dt, v));
        usei(dem_step_end(&s, 0.15 * dt));
        free(track);
    }
    use((double)strlen(dem_status_message(DEM_ERR_UNSTABLE)));
    free(s.p.x); free(s.p.y); free(s.p.vx); free(s.p.vy); free(s.p.theta); free(s.p.omega); free(s.p.fx);
    free(s.p.fy); free(s.p.torque); free(li); free(lj); free(s.b.rest); free(s.b.ai); free(s.b.aj);
    free(s.b.broken); free(s.c.i); free(s.c.j); free(s.c.bond); free(s.c.ut); free(s.work);
    free(r); free(m); free(in);
    dd.radius = 3;
    usei(dem_disc_counts(&dd, &n, &nl));
    px = NEW(n, dem_real); py = NEW(n, dem_real); lost = NEW(n, unsigned char);
    dli = NEW(nl, int); dlj = NEW(nl, int);
    if (px && py && lost && dli && dlj) usei(dem_disc_build(&dd, px, py, lost, n, dli, dlj, nl));
    free(px); free(py); free(lost); free(dli); free(dlj);
    sp.n = 6;
    px = NEW(sp.n, dem_real); py = NEW(sp.n, dem_real); pr = NEW(sp.n, dem_real);
    pw = malloc(dem_pack_work_bytes(sp.n));
    if (px && py && pr && pw) usei(dem_random_pack(&sp, px, py, pr, pw, dem_pack_work_bytes(sp.n), box));
    free(px); free(py); free(pr); free(pw);
    {
        dem_real *pz = NEW(sp.n, dem_real);
        double box3[6];
        px = NEW(sp.n, dem_real); py = NEW(sp.n, dem_real); pr = NEW(sp.n, dem_real);
        pw = malloc(dem_pack3d_work_bytes(sp.n));
        if (px && py && pz && pr && pw)
            usei(dem_random_pack3d(&sp, px, py, pz, pr, pw, dem_pack3d_work_bytes(sp.n), box3));
        free(px); free(py); free(pz); free(pr); free(pw);
    }
}

static void mechanics3d(void) {
    dem_lattice3d L = dem_default_lattice3d();
    dem_system3d s = dem_default_system3d();
    dem_stats3d st;
    dem_bond_state3d bs;
    dem_real wpx[1] = {0}, wpy[1] = {0}, wpz[1] = {0}, wnx[1] = {0}, wny[1] = {0}, wnz[1] = {1};
    dem_real wvx[1] = {0}, wvy[1] = {0}, wvz[1] = {0}, wfx[1], wfy[1], wfz[1];
    dem_real *r, *m, *in;
    double dt = 0;
    long where = -1;
    int n = 0, nl = 0, i, k, *li, *lj;
    L.nx = 1; L.ny = 1; L.nz = 2;
    usei(dem_lattice_counts3d(&L, &n, &nl));
    use(dem_lattice_site_volume3d(1));
    s.p.n = n; s.b.n = nl; s.w.n = 1; s.c.cap = 16 * n + 16;
    s.p.x = NEW(n, dem_real); s.p.y = NEW(n, dem_real); s.p.z = NEW(n, dem_real);
    s.p.vx = NEW(n, dem_real); s.p.vy = NEW(n, dem_real); s.p.vz = NEW(n, dem_real);
    s.p.qw = NEW(n, dem_real); s.p.qx = NEW(n, dem_real); s.p.qy = NEW(n, dem_real); s.p.qz = NEW(n, dem_real);
    s.p.wx = NEW(n, dem_real); s.p.wy = NEW(n, dem_real); s.p.wz = NEW(n, dem_real);
    s.p.fx = NEW(n, dem_real); s.p.fy = NEW(n, dem_real); s.p.fz = NEW(n, dem_real);
    s.p.tx = NEW(n, dem_real); s.p.ty = NEW(n, dem_real); s.p.tz = NEW(n, dem_real);
    s.p.radius = r = NEW(n, dem_real); s.p.mass = m = NEW(n, dem_real); s.p.inertia = in = NEW(n, dem_real);
    s.b.i = li = NEW(nl, int); s.b.j = lj = NEW(nl, int); s.b.rest = NEW(nl, dem_real);
    s.b.frame = NEW(DEM_BOND_FRAME3D * nl, dem_real); s.b.broken = NEW(nl, unsigned char);
    s.w.px = wpx; s.w.py = wpy; s.w.pz = wpz; s.w.nx = wnx; s.w.ny = wny; s.w.nz = wnz;
    s.w.vx = wvx; s.w.vy = wvy; s.w.vz = wvz; s.w.fx = wfx; s.w.fy = wfy; s.w.fz = wfz;
    s.c.i = NEW(s.c.cap, int); s.c.j = NEW(s.c.cap, int); s.c.bond = NEW(s.c.cap, int);
    s.c.utx = NEW(s.c.cap, dem_real); s.c.uty = NEW(s.c.cap, dem_real); s.c.utz = NEW(s.c.cap, dem_real);
    s.work_bytes = dem_work_bytes3d(&s);
    s.work = malloc(s.work_bytes);
    if (!s.p.x || !s.p.qw || !r || !m || !in || !li || !lj || !s.b.frame || !s.c.utz || !s.work) return;
    usei(dem_lattice_build3d(&L, s.p.x, s.p.y, s.p.z, n, li, lj, nl));
    for (i = 0; i < n; ++i) {
        r[i] = L.radius; m[i] = 4; in[i] = dem_sphere_inertia(m[i], r[i]); s.p.qw[i] = 1;
    }
    s.prm = dem_default_params3d();
    s.prm.bond_kn = 1e4; s.prm.bond_ks = 2e3; s.prm.bond_kt = 100; s.prm.bond_kb = 200;
    s.prm.bond_tensile_strength = 600; s.prm.bond_shear_strength = 700;
    s.prm.contact_kn = 1e4; s.prm.contact_kt = 2.5e3; s.prm.gravity_z = -9.81; s.prm.skin = 0.2;
    usei(dem_check_unbonded3d(&s, &where));
    usei(dem_bonds_init3d(&s));
    usei(dem_check3d(&s, &where));
    usei(dem_critical_dt3d(&s, &dt));
    usei(dem_prepare3d(&s));
    for (k = 0; k < 10; ++k) usei(dem_step3d(&s, 0.15 * dt));
    if (dem_get_stats3d(&s, &st) == DEM_OK) use(st.total);
    if (dem_bond_state_of3d(&s, 0, &bs) == DEM_OK) use(bs.sigma);
    free(s.p.x); free(s.p.y); free(s.p.z); free(s.p.vx); free(s.p.vy); free(s.p.vz);
    free(s.p.qw); free(s.p.qx); free(s.p.qy); free(s.p.qz); free(s.p.wx); free(s.p.wy); free(s.p.wz);
    free(s.p.fx); free(s.p.fy); free(s.p.fz); free(s.p.tx); free(s.p.ty); free(s.p.tz);
    free(r); free(m); free(in); free(li); free(lj); free(s.b.rest); free(s.b.frame); free(s.b.broken);
    free(s.c.i); free(s.c.j); free(s.c.bond); free(s.c.utx); free(s.c.uty); free(s.c.utz); free(s.work);
    {
        dem_cylinder3d cyl = dem_default_cylinder3d();
        dem_real *cx, *cy, *cz;
        int *cli, *clj, *map, nk = 0, nlk = 0;
        cyl.radius = 1.5; cyl.z1 = 6;
        usei(dem_core_lattice3d(DEM_FCC3D, (dem_real)0.5, &cyl, &L));
        if (dem_lattice_counts3d(&L, &n, &nl) != DEM_OK) return;
        cx = NEW(n, dem_real); cy = NEW(n, dem_real); cz = NEW(n, dem_real);
        cli = NEW(nl, int); clj = NEW(nl, int); map = NEW(n, int);
        if (cx && cy && cz && cli && clj && map && dem_lattice_build3d(&L, cx, cy, cz, n, cli, clj, nl) == DEM_OK)
            usei(dem_cut_cylinder3d(&cyl, n, cx, cy, cz, nl, cli, clj, map, &nk, &nlk));
        free(cx); free(cy); free(cz); free(cli); free(clj); free(map);
    }
}

static void gas(void) {
    enum { NX = 8, NY = 6, NC = NX * NY };
    static unsigned char type[NC];
    static lbm_real frac[NC], rho[NC], ux[NC], uy[NC];
    static int owner[NC], obstacle[NC];
    lbm_real dx[1] = {4}, dy[1] = {3}, dr[1] = {(lbm_real)1.5}, fx[1], fy[1], tq[1], amount[1] = {(lbm_real)0.01};
    lbm_real excess[1], feq[9], dm[1] = {(lbm_real)0.001}, ofx[1], ofy[1], otq[1], opx[1] = {0}, opy[1] = {0};
    unsigned char active[1] = {1};
    long cell[64], add_at[1] = {NX + 1};
    lbm_grid g = lbm_default_grid();
    lbm_edge e = lbm_default_edge();
    lbm_disks d = lbm_default_disks();
    lbm_units u;
    lbm_stats st;
    size_t cap;
    int x, i;
    usei(lbm_units_check(1e-5, 1e-3, 1e-4, 0.1, 0.1, &u));
    use(lbm_tau_from_nu(1e-5, 1e-3, 1e-4) + lbm_nu_from_tau(0.8, 1e-3, 1e-4) + lbm_dt_from_tau(1e-5, 1e-3, 0.8) +
        lbm_to_lattice_velocity(0.1, 1e-3, 1e-4) + lbm_to_lattice_accel(9.81, 1e-3, 1e-4));
    for (i = 0; i < 9; ++i) usei(lbm_cx(i) + lbm_cy(i) + lbm_opposite(i));
    use((double)lbm_weight(5));
    lbm_equilibrium(1, (lbm_real)0.01, 0, feq);
    use((double)feq[0]);
    use((double)e.rho);
    for (x = 0; x < NX; ++x) {
        type[x] = type[x + NX * (NY - 1)] = LBM_SOLID;
        obstacle[x] = 0;
        obstacle[x + NX * (NY - 1)] = 0;
    }
    for (i = NX; i < NC - NX; ++i) obstacle[i] = -1;
    for (i = 0; i < NC; ++i) { rho[i] = 1; ux[i] = 0; uy[i] = 0; }
    use((double)lbm_cells(NX, NY));
    g.work_bytes = lbm_work_bytes(NX, NY);
    g.work = malloc(g.work_bytes);
    if (!g.work) return;
    usei(lbm_attach(&g, NX, NY, type));
    g.collision = LBM_TRT;
    g.tau = (lbm_real)0.8;
    g.force[0] = (lbm_real)1e-6;
    g.obstacle = obstacle;
    g.n_obstacles = 1;
    usei(lbm_init_uniform(&g, 1, 0, 0));
    usei(lbm_init_equilibrium(&g, rho, ux, uy));
    d.n = 1; d.x = dx; d.y = dy; d.r = dr; d.fx = fx; d.fy = fy; d.torque = tq;
    usei(lbm_psm_map(&g, &d, type, frac, owner));
    {   /* the map again, recomputed where the disks moved (its block zeroed: the first call in full) */
        static double track[1024];
        size_t tb = lbm_psm_track_bytes(NX, NY, d.n);
        if (tb <= sizeof track) usei(lbm_psm_update(&g, &d, type, frac, owner, track, tb));
        if (tb <= sizeof track) usei(lbm_psm_update(&g, &d, type, frac, owner, track, tb));
    }
    usei(lbm_check(&g, NULL));
    {   /* a sub-grid's exchange with itself across its x cut (SUB-GRIDS) */
        lbm_real hb[64];
        size_t hn;
        g.left.kind = g.right.kind = LBM_EDGE_HALO;
        hn = lbm_halo_count(&g, LBM_HALO_LEFT);
        if (hn <= 64 && lbm_halo_pack(&g, LBM_HALO_RIGHT, hb, 64) == LBM_OK)
            usei(lbm_halo_unpack(&g, LBM_HALO_LEFT, hb, hn));
        usei(lbm_step(&g));
        g.left.kind = g.right.kind = LBM_EDGE_PERIODIC;
    }
    usei(lbm_step(&g));
    if (lbm_populations(&g, NX + 1, feq) == LBM_OK) usei(lbm_set_populations(&g, NX + 1, feq));
    {   /* a restore keeps the layout's parity */
        int odd = 0;
        if (lbm_get_parity(&g, &odd) == LBM_OK) usei(odd);
        usei(lbm_set_parity(&g, 3));
    }
    usei(lbm_add_mass(&g, 1, add_at, dm));
    cap = lbm_release_capacity(&g, &d, 1);
    if (cap <= 64) usei(lbm_release(&g, &d, 1, amount, cell, dm, cap));
    usei(lbm_sample(&g, &d, 1, 1, active, excess));
    {   /* the neighbourhoods kept by a sample for the next release */
        static double hood[4096];
        size_t hb = lbm_hood_bytes(&g, &d, 1);
        if (hb <= sizeof hood) usei(lbm_sample_keep(&g, &d, 1, 1, active, excess, hood, hb));
        if (cap <= 64) usei(lbm_release_kept(&g, &d, 1, amount, cell, dm, cap, hood, hb));
    }
    usei(lbm_cover_cell(&g, type, NX + 1, NX + 2, 1));
    usei(lbm_moments(&g, rho, ux, uy));
    usei(lbm_obstacle_forces(&g, ofx, ofy, otq, opx, opy));
    if (lbm_get_stats(&g, &st) == LBM_OK) use(st.mass);
    use((double)strlen(lbm_status_message(LBM_ERR_NO_FLUID)));
    free(g.work);
}

/* interpolated bounce-back: a disk moving through a periodic box */
static void ibb(void) {
    enum { NX = 16, NY = 12, NC = NX * NY, CAP = 512 };
    static unsigned char type[NC];
    static int owner[NC], ldisk[CAP];
    static long lcell[CAP];
    static unsigned char ldir[CAP];
    static lbm_real lq[CAP], lsave[2 * CAP];
    lbm_real dx[1] = {(lbm_real)7.3}, dy[1] = {(lbm_real)5.8}, dr[1] = {(lbm_real)3.2}, vx[1] = {(lbm_real)0.01};
    lbm_real fx[1], fy[1], tq[1];
    lbm_grid g = lbm_default_grid();
    lbm_disks d = lbm_default_disks();
    lbm_ibb b = lbm_default_ibb();
    int i, k;
    for (i = 0; i < NC; ++i) owner[i] = -1;
    g.work_bytes = lbm_work_bytes(NX, NY);
    g.work = malloc(g.work_bytes);
    if (!g.work) return;
    usei(lbm_attach(&g, NX, NY, type));
    usei(lbm_init_uniform(&g, 1, 0, 0));
    d.n = 1; d.x = dx; d.y = dy; d.r = dr; d.vx = vx; d.fx = fx; d.fy = fy; d.torque = tq;
    b.cap = CAP; b.cell = lcell; b.dir = ldir; b.q = lq; b.disk = ldisk; b.save = lsave;
    use((double)lbm_ibb_capacity(&g, &d));
    use(lbm_ibb_fraction(2, 0, 3, 1.5));
    for (k = 0; k < 3; ++k) {
        dx[0] = (lbm_real)(7.3 + 0.01 * k);
        usei(lbm_ibb_map(&g, &d, type, owner, &b));
        g.ibb = &b;
        usei(lbm_step(&g));
    }
    use((double)fx[0] + g.ibb_mass);
    free(g.work);
}

static void gas3d(void) {
    enum { NX = 8, NY = 7, NZ = 6, NC = NX * NY * NZ };
    static unsigned char type[NC];
    static lbm_real frac[NC], rho[NC], ux[NC], uy[NC], uz[NC];
    static int owner[NC];
    lbm_real sx[1] = {(lbm_real)3.6}, sy[1] = {(lbm_real)3.2}, sz[1] = {(lbm_real)2.7}, sr[1] = {(lbm_real)1.8};
    lbm_real fx[1], fy[1], fz[1], tx[1], ty[1], tz[1], feq[19], dm[1] = {(lbm_real)0.001};
    long add_at[1] = {1}, where = -1;
    int i, k;
    lbm_grid3d g = lbm_default_grid3d();
    lbm_spheres3d s = lbm_default_spheres3d();
    lbm_stats st;
    for (i = 0; i < 19; ++i) usei(lbm_cx3d(i) + lbm_cy3d(i) + lbm_cz3d(i) + lbm_opposite3d(i));
    use((double)lbm_weight3d(7));
    lbm_equilibrium3d(1, (lbm_real)0.01, 0, 0, feq);
    use((double)lbm_cells3d(NX, NY, NZ));
    g.work_bytes = lbm_work_bytes3d(NX, NY, NZ);
    g.work = malloc(g.work_bytes);
    if (!g.work) return;
    usei(lbm_attach3d(&g, NX, NY, NZ, type));
    g.collision = LBM_TRT;
    g.tau = (lbm_real)0.8;
    g.force[0] = (lbm_real)1e-6;
    g.face[4].kind = g.face[5].kind = LBM_FACE_WALL;
    g.face[5].u[0] = (lbm_real)0.01;
    for (i = 0; i < NC; ++i) { rho[i] = 1; ux[i] = uy[i] = uz[i] = 0; }
    usei(lbm_init_uniform3d(&g, 1, 0, 0, 0));
    usei(lbm_init_equilibrium3d(&g, rho, ux, uy, uz));
    s.n = 1; s.x = sx; s.y = sy; s.z = sz; s.r = sr;
    s.fx = fx; s.fy = fy; s.fz = fz; s.tx = tx; s.ty = ty; s.tz = tz;
    usei(lbm_psm_map3d(&g, &s, type, frac, owner));
    usei(lbm_check3d(&g, &where));
    for (k = 0; k < 3; ++k) usei(lbm_step3d(&g));
    if (lbm_populations3d(&g, NX + 1, feq) == LBM_OK) usei(lbm_set_populations3d(&g, NX + 1, feq));
    usei(lbm_add_mass3d(&g, 1, add_at, dm));
    usei(lbm_moments3d(&g, rho, ux, uy, uz));
    if (lbm_get_stats3d(&g, &st) == LBM_OK) use(st.mass + (double)fx[0] + (double)tz[0] + g.wall_force[2]);
    {
        static long cl[NC];
        static lbm_real dmv[NC];
        lbm_real amt[1] = {(lbm_real)0.01}, ex[1];
        size_t cap = lbm_release_capacity3d(&g, &s, 1);
        if (cap <= NC) usei(lbm_release3d(&g, &s, 1, amt, cl, dmv, cap));
        usei(lbm_sample3d(&g, &s, 1, 1, NULL, ex));
        usei(lbm_cover_cell3d(&g, type, 0, 1, 1));
        use((double)ex[0] + g.removed);
    }
    free(g.work);
}

int main(void) {
    diffusion();
    ibb();
    cells();
    analytic();
    mechanics();
    mechanics3d();
    gas();
    gas3d();
    printf("every_call: done (%g, %ld)\n", sink, isink);
    return 0;
}
EOF

# every public function is called
missing=""
for h in coaldiff.h dem.h lbm.h; do
  for f in $(grep -oE "^(CD|DEM|LBM)_FN [^(]*[^a-z0-9_](cd|dem|lbm)_[a-z0-9_]+\(" "$h" |
             sed -E 's/.*[^a-z0-9_]((cd|dem|lbm)_[a-z0-9_]+)\($/\1/' | grep -vE '^(cd|dem|lbm)__'); do
    grep -qE "(^|[^a-z0-9_])$f\(" "$tmp/every_call.c" || missing="$missing $f"
  done
done

pass=0; fail=0; rows=""
record() { # unit real lang compiler ok
  if [ "$5" = 1 ]; then pass=$((pass + 1)); else fail=$((fail + 1)); fi
  rows="$rows
$1|$2|$3 $4|$5"
}
have() { command -v "$1" >/dev/null 2>&1; }

if [ -n "$missing" ]; then
  echo "strict: tools/strict_builds.sh's every-call unit does not call:$missing" >&2
  fail=$((fail + 1))
fi

for real in double float; do
  def="-DCD_REAL=$real -DDEM_REAL=$real -DLBM_REAL=$real"
  for unit in alone_coaldiff alone_dem alone_lbm all_three every_call; do
    case $unit in alone_*) name="${unit#alone_}.h" ;; all_three) name="all three" ;; *) name="every call" ;; esac
    for cc in gcc clang; do
      if ! have $cc; then
        echo "strict: $cc is not installed"
        [ "${STRICT_ALLOW_MISSING:-0}" = 1 ] || record "$name" $real c99 $cc 0
        continue
      fi
      out="$tmp/$unit-$real-$cc"
      if [ $unit = every_call ]; then
        $cc -std=c99 $W -Wstrict-prototypes $def -O2 -I. "$tmp/$unit.c" -o "$out" -lm >"$out.log" 2>&1 &&
          "$out" >>"$out.log" 2>&1
      else
        $cc -std=c99 $W -Wstrict-prototypes $def -O2 -I. -c "$tmp/$unit.c" -o "$out.o" >"$out.log" 2>&1
      fi
      if [ $? = 0 ]; then record "$name" $real c99 $cc 1; else
        record "$name" $real c99 $cc 0
        echo "strict: FAIL $name, $real, $cc -std=c99:"; sed 's/^/  /' "$out.log" | head -n 40
      fi
    done
    for cxx in g++ clang++; do
      for std in c++11 c++17 c++20; do
        if ! have $cxx; then
          [ "${STRICT_ALLOW_MISSING:-0}" = 1 ] || record "$name" $real $std $cxx 0
          continue
        fi
        out="$tmp/$unit-$real-$cxx-$std"
        if [ $unit = every_call ]; then
          $cxx -std=$std $W $def -O2 -I. -x c++ "$tmp/$unit.c" -o "$out" -lm >"$out.log" 2>&1 &&
            "$out" >>"$out.log" 2>&1
        else
          $cxx -std=$std $W $def -O2 -I. -x c++ -c "$tmp/$unit.c" -o "$out.o" >"$out.log" 2>&1
        fi
        if [ $? = 0 ]; then record "$name" $real $std $cxx 1; else
          record "$name" $real $std $cxx 0
          echo "strict: FAIL $name, $real, $cxx -std=$std:"; sed 's/^/  /' "$out.log" | head -n 40
        fi
      done
    done
  done
done

# the matrix: one line per unit and real type, one column per language and compiler
echo "strict: W = $W (C adds -Wstrict-prototypes), -O2"
printf '%-12s %-6s' unit real
for col in "c99 gcc" "c99 clang" "c++11 g++" "c++17 g++" "c++20 g++" "c++11 clang++" "c++17 clang++" "c++20 clang++"; do
  printf ' %-13s' "$col"
done
printf '\n'
for real in double float; do
  for name in coaldiff.h dem.h lbm.h "all three" "every call"; do
    printf '%-12s %-6s' "$name" $real
    for col in "c99 gcc" "c99 clang" "c++11 g++" "c++17 g++" "c++20 g++" "c++11 clang++" "c++17 clang++" "c++20 clang++"; do
      cell=$(printf '%s\n' "$rows" | awk -F'|' -v u="$name" -v r=$real -v c="$col" '$1 == u && $2 == r && $3 == c { print ($4 == 1 ? "ok" : "FAIL") }')
      printf ' %-13s' "${cell:--}"
    done
    printf '\n'
  done
done
echo "$pass passed, $fail failed"
[ $fail = 0 ]
