/* bench_scene.c - "model only what a scene requires", measured.

   The crushing scene of examples/crush (2006 bonded disks, two plates, gas diffusing
   along the intact bonds; built here by bench_sample.h with its defaults,
   bs_spec_crush), stepped as examples/crush steps it, with one feature at a time
   switched off, from the SAME state: each variant starts from a copy of one
   snapshot, so every variant does the same work except for the feature it drops.
   Two snapshots: the intact sample (t = 0) and the crushed one (t = 22, several
   hundred bonds broken, frictional contacts along the cracks).

   VARIANTS (one mechanical step each = dem_step [+ cd_open_links when a bond broke,
   cd_advance Euler])
     full            everything examples/crush runs
     no_diffusion    the DEM alone (no cd_advance, no link bookkeeping)
     no_rotation     prm.rotation = 0 (no torques, theta and omega held)
     no_friction     friction = wall_friction = 0 (no tangential springs)
     no_breaking     strengths infinite (no breaking test)
     central_bonds   bond_ks = bond_kb = 0 (no bond angles)
     fluid_hook      p.fx_ext, fy_ext, torque_ext pointed at zeros (what the
                     fluid coupling's entry costs the DEM when it carries nothing)
     diffusion_only  cd_advance alone on the scene's links and roles (no DEM)
     bare_kernel     the same Euler update written as plainly as it can be:
                     one loop over links, one over particles, no checks, no
                     budget (the "bare link kernel" a diffusion-only scene
                     should run at)
   Each variant is timed in blocks of STEPS steps, the blocks of all variants
   interleaved round by round (a burst of load from other jobs falls on all
   alike); the median block gives us per step, in this thread's CPU time
   (bench_util.h's bu_cpu_now).

   OUTPUT: bench: scene_<snapshot>_<variant> X us/step, and
     bench: scene_<snapshot>_feature_<name> X us/step (= full - variant: what
       the feature costs; negative within noise means it costs nothing)
     bench: scene_<snapshot>_sum_of_parts R ratio (full / (no_diffusion + diffusion_only))
     bench: scene_<snapshot>_diffusion_vs_bare R ratio (diffusion_only / bare_kernel)
   The crush scene without fluid does not include lbm.h at all (header-only,
   static inline: nothing of it is compiled in), so it pays nothing for the
   LBM by construction; fluid_hook measures the one entry point the coupling
   adds to dem.h.

   BUILD AND RUN (from the repository root)
     cc -std=c99 -O2 -I. bench/bench_scene.c -o bench_scene -lm && ./bench_scene [--quick]
*/
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "coaldiff.h"
#include "dem.h"
#include "bench_sample.h"

enum { V_FULL, V_NO_DIFFUSION, V_NO_ROTATION, V_NO_FRICTION, V_NO_BREAKING, V_CENTRAL, V_HOOK,
       V_DIFFUSION_ONLY, V_BARE, V_COUNT };
static const char *const VNAME[V_COUNT] = {"full", "no_diffusion", "no_rotation", "no_friction", "no_breaking",
                                           "central_bonds", "fluid_hook", "diffusion_only", "bare_kernel"};

#define MAX_REPEATS 15

/* dst := src for two samples built by bs_build from the same spec: every evolving
   array, dem.h's work (Verlet list, grid, references) and the scalar state, so that
   dst continues exactly as src would. */
static void scene_copy(bs_sample *dst, const bs_sample *src) {
    size_t n = (size_t)src->n, nb = (size_t)src->nb, cap = (size_t)src->cap;
    dem_system s = dst->s;
    cd_system d = dst->d;
#define CP(f, cnt) memcpy(dst->f, src->f, sizeof *src->f * (cnt))
    CP(x, n); CP(y, n); CP(vx, n); CP(vy, n); CP(th, n); CP(om, n); CP(fx, n); CP(fy, n); CP(tq, n);
    CP(rest, nb); CP(ai, nb); CP(aj, nb); CP(broken, nb); CP(ci, cap); CP(cj, cap); CP(cb, cap); CP(cut, cap);
    CP(c, n); CP(g, nb); CP(kenv, n); CP(cenv, n); CP(role, n);
    CP(wpx, 2); CP(wpy, 2); CP(wvx, 2); CP(wvy, 2); CP(wfx, 2); CP(wfy, 2);
#undef CP
    memcpy(dst->dwork, src->dwork, src->s.work_bytes);
    /* the structs' scalars, keeping dst's own pointers */
    s.c.n = src->s.c.n; s.prm = src->s.prm; s.n_broken = src->s.n_broken;
    s.n_broken_total = src->s.n_broken_total; s.n_touching = src->s.n_touching;
    s.rebuilds = src->s.rebuilds; s.prep = src->s.prep; s.t = src->s.t;
    dst->s = s;
    d.dt_max = src->d.dt_max; d.released = src->d.released; d.rounding = src->d.rounding;
    dst->d = d;
}

/* The bare Euler update on the scene's links and roles (exposed: to c_env). */
static void bare_step(bs_sample *sc, double dt, double *CD_RESTRICT dn) {
    const int *CD_RESTRICT li = sc->bi, *CD_RESTRICT lj = sc->bj;
    const double *CD_RESTRICT g = sc->g, *CD_RESTRICT k = sc->kenv, *CD_RESTRICT ce = sc->cenv;
    double *CD_RESTRICT c = sc->c, inv_m = 1 / sc->d.p.measure_all;
    int i, l;
    memset(dn, 0, sizeof *dn * (size_t)sc->n);
    for (l = 0; l < sc->nb; ++l) {
        double q = dt * g[l] * (c[li[l]] - c[lj[l]]);
        dn[li[l]] -= q;
        dn[lj[l]] += q;
    }
    for (i = 0; i < sc->n; ++i) c[i] += (dn[i] - dt * k[i] * (c[i] - ce[i])) * inv_m;
}

/* One mechanical step of the variant; 0 on success. */
static int step(bs_sample *sc, int v, double dt, double *dn) {
    int st;
    if (v == V_BARE) { bare_step(sc, dt, dn); return 0; }
    if (v != V_DIFFUSION_ONLY) {
        if ((st = dem_step(&sc->s, dt)) != DEM_OK) {
            fprintf(stderr, "bench_scene: %s: dem_step: %s\n", VNAME[v], dem_status_message(st));
            return -1;
        }
        if (v == V_NO_DIFFUSION) return 0;
        if (bs_open_broken(sc) < 0) return -1;
    }
    if ((st = cd_advance(&sc->d, CD_EULER, dt)) != CD_OK) {
        fprintf(stderr, "bench_scene: %s: cd_advance: %s\n", VNAME[v], cd_status_message(st));
        return -1;
    }
    return 0;
}

/* Switches the variant's feature off in sc (a fresh copy of the snapshot). */
static void configure(bs_sample *sc, int v, double *zeros) {
    dem_params *q = &sc->s.prm;
    if (v == V_NO_ROTATION) q->rotation = 0;
    if (v == V_NO_FRICTION) { q->friction = 0; q->wall_friction = 0; }
    if (v == V_NO_BREAKING) { q->bond_tensile_strength = HUGE_VAL; q->bond_shear_strength = HUGE_VAL; }
    if (v == V_CENTRAL) { q->bond_ks = 0; q->bond_kb = 0; }
    sc->s.p.fx_ext = sc->s.p.fy_ext = sc->s.p.torque_ext = v == V_HOOK ? zeros : NULL;
}

static int run_snapshot(const char *label, bs_sample *snap, bs_sample *work, double dt, int steps, int repeats,
                        double *dn, double *zeros) {
    double t[V_COUNT][MAX_REPEATS], us[V_COUNT];
    int v, r, k;
    for (r = 0; r < repeats; ++r)
        for (v = 0; v < V_COUNT; ++v) {
            double t0;
            scene_copy(work, snap);
            configure(work, v, zeros);
            t0 = bu_cpu_now();
            for (k = 0; k < steps; ++k)
                if (step(work, v, dt, dn)) return -1;
            t[v][r] = (bu_cpu_now() - t0) / steps * 1e6;
        }
    for (v = 0; v < V_COUNT; ++v) {
        bu_stats st = bu_summary(t[v], repeats);
        us[v] = st.median;
        printf("# scene_%s_%s: %.2f us/step median (%.2f..%.2f)\n", label, VNAME[v], st.median, st.min, st.max);
        bu_report(us[v], "us/step", BU_NO_ROOFLINE, "scene_%s_%s", label, VNAME[v]);
    }
    printf("# scene_%s: the cost of each feature = full - the variant without it (us/step, medians; "
           "noise is a few %% of full)\n", label);
    bu_report(us[V_FULL] - us[V_NO_DIFFUSION], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_diffusion", label);
    bu_report(us[V_FULL] - us[V_NO_ROTATION], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_rotation", label);
    bu_report(us[V_FULL] - us[V_NO_FRICTION], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_friction", label);
    bu_report(us[V_FULL] - us[V_NO_BREAKING], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_breaking", label);
    bu_report(us[V_FULL] - us[V_CENTRAL], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_bond_angles", label);
    bu_report(us[V_HOOK] - us[V_FULL], "us/step", BU_NO_ROOFLINE, "scene_%s_feature_fluid_hook", label);
    bu_report(us[V_FULL] / (us[V_NO_DIFFUSION] + us[V_DIFFUSION_ONLY]), "ratio", BU_NO_ROOFLINE,
              "scene_%s_sum_of_parts", label);
    bu_report(us[V_DIFFUSION_ONLY] / us[V_BARE], "ratio", BU_NO_ROOFLINE, "scene_%s_diffusion_vs_bare", label);
    return 0;
}

int main(int argc, char **argv) {
    bs_spec sp = bs_spec_crush();
    bs_sample snap, work;
    double dt, t_crushed = 22, *dn, *zeros;
    int steps = 400, repeats = 11, k, nb = 0;
    long n_warm;
    if (argc > 1 && !strcmp(argv[1], "--quick")) { steps = 100; repeats = 3; }
    else if (argc > 1) { fprintf(stderr, "usage: %s [--quick]\n", argv[0]); return 2; }
    bu_set_cpu_clock(1);
    bu_begin("scene");
    if (bs_build(&snap, &sp) || bs_build(&work, &sp)) return 1;
    dt = 0.15 * snap.dt_crit;
    dn = calloc((size_t)snap.n, sizeof *dn);
    zeros = calloc((size_t)snap.n, sizeof *zeros);
    if (!dn || !zeros) return 1;
    printf("# scene: examples/crush's scene, %d disks, %d bonds, dt = %.4g (0.15 dt_crit), "
           "%d steps per block, %d blocks per variant, interleaved\n", snap.n, snap.nb, dt, steps, repeats);
    if (run_snapshot("intact", &snap, &work, dt, steps, repeats, dn, zeros)) return 1;
    n_warm = (long)ceil(t_crushed / dt);
    for (k = 0; k < n_warm; ++k)
        if (step(&snap, V_FULL, dt, dn)) return 1;
    for (k = 0; k < snap.nb; ++k) nb += snap.broken[k];
    printf("# crushed snapshot at t = %.3g: %d bonds broken, %d pairs touching\n", snap.s.t, nb, snap.s.n_touching);
    if (run_snapshot("crushed", &snap, &work, dt, steps, repeats, dn, zeros)) return 1;
    bs_free(&snap); bs_free(&work); free(dn); free(zeros);
    bu_end();
    return 0;
}
