/* bench_dem.c - particle-steps per second of dem.h on a crushing scene, with and
   without coaldiff.h diffusion on the bonds, from 10^3 to 10^6 particles, and how
   flat the cost per particle-step is over that range.

   THE SCENE (bench_sample.h, bs_spec_esys: the same in bench/peers/esys_crush.py,
   which runs Esys-Particle): a sealed bonded hexagonal sample of aspect rows : cols
   = 68 : 30 (the paper's 2006-disk sample), scaled by s = sqrt(N / 2006): rows =
   68 s, cols = 30 s. Disks r = 1 m, density 1 kg/m^2 (m = pi r^2, I = m r^2 / 2).
   A bond on every touching pair: kn = 1e4 N/m, ks = 5e3 N/m, kb = 1e3 N m/rad,
   lambda = 1, tensile and shear strength 100 Pa. Contacts: kn = 1e4, kt = 5e3,
   e = 1 (no dashpot), mu = 0.5 between disks, frictionless walls. Viscous damping
   0.05 / s, no gravity, skin 0.2 r. Two velocity-driven plates, the floor y = 0
   and the roof one radius above the top row, move towards each other at 0.01 m/s
   each (the sample stays intact over the timed steps). dt = 0.1 dem_critical_dt.
   Diffusion (the _diffusion lines): coaldiff.h, one link per bond, conductance
   D_p = 1, the paper's exposure ((6 - bonds) D_p to the outside, D_p more per
   broken bond through cd_open_links), c = 1 at the start; cd_advance(CD_EULER, dt)
   after every dem_step (dt is far below cd's dt_max: one Euler step).

   WHAT IS TIMED (monotonic wall time; the CPU share is printed against other jobs)
   Only the stepping loop (dem_step, the broken-bond bookkeeping and cd_advance when
   diffusion is on); building and preparing are not. All sizes are built first;
   per size, after 3 warm-up steps, the step count is calibrated on 3 more for
   >= 0.3 s per repeat. Then rounds: in each round every size runs one diffusion-off and one
   diffusion-on repeat, on its continuing mechanical state, so that a burst of load
   from other jobs falls on all sizes and both modes alike; 5 repeats up to 10^4
   particles, 3 above. Mparticle-steps/s = n steps / seconds / 1e6, the median.
   dem_cost_flatness = max / min over sizes of the median ns per particle-step
   (diffusion off). "# " lines: list rebuilds and bond breaks in the timed steps,
   contacts per disk, the time of one list rebuild with the forces (dem_prepare,
   the public call that does it) per disk, the working set.

   LINES
     bench: dem_crush_N<n>            Mparticle-steps/s
     bench: dem_crush_N<n>_diffusion  Mparticle-steps/s
     bench: dem_cost_flatness         ratio

   BUILD AND RUN (from the repository root)
     cc -std=c99 -O2 -I. bench/bench_dem.c -o bench_dem -lm && ./bench_dem
     ./bench_dem [--quick] [--max-n N]
     ./bench_dem --rows 68 --cols 30 --steps 2000 [--repeats 3] [--check]
         one size, a fixed number of steps (bench/peers/esys_crush.sh uses this for
         the side-by-side run); prints bench: dem_crush_N<n>. --check: the plates'
         forces every steps / 5 steps, untimed (to compare with Esys-Particle's). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "bench_util.h"
#include "coaldiff.h"
#include "dem.h"
#include "bench_sample.h"

#define BD_DT_FRACTION 0.1
#define BD_MAX_REPEATS 15

typedef struct bd_tally {
    long broken, rebuilds;
    double cpu, wall; /* this thread's CPU time and wall time in the runs, s */
} bd_tally;

static double bd_held(const cd_system *d) {
    cd_stats st;
    return cd_get_stats(d, &st) == CD_OK ? st.total : (double)NAN;
}

/* Runs `steps` steps; the seconds taken, or -1 on a failure (reported). */
static double bd_run(bs_sample *b, double dt, long steps, int diffusion, bd_tally *t) {
    long k, r0 = b->s.rebuilds;
    int st = DEM_OK, cst = CD_OK;
    double c0 = bu_cpu_now(), t0 = bu_now(), el;
    for (k = 0; k < steps; ++k) {
        if ((st = dem_step(&b->s, dt)) != DEM_OK) break;
        if (b->s.n_broken) {
            t->broken += b->s.n_broken;
            if (bs_open_broken(b) < 0) return -1;
        }
        if (diffusion && (cst = cd_advance(&b->d, CD_EULER, dt)) != CD_OK) break;
    }
    el = bu_now() - t0;
    t->cpu += bu_cpu_now() - c0;
    t->wall += el;
    t->rebuilds += b->s.rebuilds - r0;
    if (st != DEM_OK) { fprintf(stderr, "dem_step: %s\n", dem_status_message(st)); return -1; }
    if (cst != CD_OK) { fprintf(stderr, "cd_advance: %s\n", cd_status_message(cst)); return -1; }
    return el;
}

typedef struct bd_case {
    char name[64];
    int rows, cols, repeats;
    long steps;
    bs_sample b;
    double dt;
    bd_tally toff, ton;
    double t_off[BD_MAX_REPEATS], t_on[BD_MAX_REPEATS], setup, total0;
    double ns_off, ns_on; /* medians, ns per particle-step */
} bd_case;

/* Builds the scene, warms up (3 steps, diffusion on) and fixes the step count from
   the time of 3 more. */
static int bd_case_prepare(bd_case *c, long fixed_steps, double min_time) {
    bs_spec sp = bs_spec_esys(c->rows, c->cols);
    double el, t0 = bu_now();
    if (bs_build(&c->b, &sp)) return -1;
    c->dt = BD_DT_FRACTION * c->b.dt_crit;
    c->setup = bu_now() - t0;
    c->total0 = bd_held(&c->b.d);
    if (bd_run(&c->b, c->dt, 3, 1, &c->ton) < 0) return -1; /* page faults, caches */
    if ((el = bd_run(&c->b, c->dt, 3, 1, &c->ton)) < 0) return -1;
    c->steps = fixed_steps;
    if (c->steps <= 0) {
        double per = el / 3;
        c->steps = (long)ceil(min_time / (per > 1e-9 ? per : 1e-9));
        if (c->steps < 3) c->steps = 3;
    }
    memset(&c->toff, 0, sizeof c->toff);
    memset(&c->ton, 0, sizeof c->ton);
    return 0;
}

static void bd_case_report(bd_case *c) {
    bs_sample *b = &c->b;
    double ps = (double)c->steps * b->n, t_reb = HUGE_VAL, cpu, wall;
    bu_stats off = bu_summary(c->t_off, c->repeats), on = bu_summary(c->t_on, c->repeats);
    int r, k;
    c->ns_off = off.median / ps * 1e9;
    c->ns_on = on.median / ps * 1e9;
    /* untimed, after the measurement: one list rebuild with the first forces
       (dem_prepare), best of 5 batches of >= 20 ms (or one call) */
    for (r = 0; r < 5; ++r) {
        double t1 = bu_now(), t2;
        k = 0;
        do { dem_prepare(&b->s); ++k; } while ((t2 = bu_now()) - t1 < 0.02);
        if ((t2 - t1) / k < t_reb) t_reb = (t2 - t1) / k;
    }
    cpu = c->toff.cpu + c->ton.cpu;
    wall = c->toff.wall + c->ton.wall;
    printf("# %s: %d x %d, n = %d, bonds = %d (%.2f / disk), contact list %d (%.2f / disk), "
           "working set %.0f MiB, set-up %.2f s\n", c->name, c->rows, c->cols, b->n, b->nb,
           (double)b->nb / b->n, b->s.c.n, (double)b->s.c.n / b->n, (double)b->bytes / 1048576.0, c->setup);
    printf("# %s: %ld steps x %d repeats per mode, dt = %.4g s; in the timed steps (both modes) %ld rebuilds, "
           "%ld bonds broken; plate gap closed by %.3g m; budget drift %.1e (relative); CPU / wall time %.0f %%%s\n",
           c->name, c->steps, c->repeats, c->dt, c->toff.rebuilds + c->ton.rebuilds, c->toff.broken + c->ton.broken,
           2 * bs_spec_esys(1, 1).plate_speed * b->s.t, (bd_held(&b->d) - c->total0) / c->total0, 100 * cpu / wall,
           cpu < 0.9 * wall ? " (WARNING: other jobs took the core part of the time)" : "");
    printf("# %s: ns per particle-step, medians (fastest..slowest repeat): mechanics %.1f (%.1f..%.1f), with "
           "diffusion %.1f (%.1f..%.1f); one rebuild with the forces (dem_prepare) %.1f ns per disk\n", c->name,
           c->ns_off, off.min / ps * 1e9, off.max / ps * 1e9, c->ns_on, on.min / ps * 1e9, on.max / ps * 1e9,
           t_reb / b->n * 1e9);
    bu_report(1e3 / c->ns_off, "Mparticle-steps/s", BU_NO_ROOFLINE, "%s", c->name);
    bu_report(1e3 / c->ns_on, "Mparticle-steps/s", BU_NO_ROOFLINE, "%s_diffusion", c->name);
}

/* All cases built first, then rounds: in each, every size runs its diffusion-off and
   diffusion-on repeat, so a burst of load from other jobs falls on all sizes alike. */
static int bd_cases(bd_case *c, int nc, long fixed_steps, double min_time) {
    int k, r, rounds = 0, rc = 0;
    for (k = 0; k < nc && rc == 0; ++k) {
        if (bd_case_prepare(&c[k], fixed_steps, min_time)) rc = -1;
        if (c[k].repeats > rounds) rounds = c[k].repeats;
    }
    for (r = 0; r < rounds && rc == 0; ++r)
        for (k = 0; k < nc && rc == 0; ++k) {
            if (r >= c[k].repeats) continue;
            if ((c[k].t_off[r] = bd_run(&c[k].b, c[k].dt, c[k].steps, 0, &c[k].toff)) < 0 ||
                (c[k].t_on[r] = bd_run(&c[k].b, c[k].dt, c[k].steps, 1, &c[k].ton)) < 0)
                rc = -1;
        }
    for (k = 0; k < nc; ++k) {
        if (rc == 0) bd_case_report(&c[k]);
        bs_free(&c[k].b);
    }
    return rc;
}

/* --check: the plates' forces every steps / 5 steps from the start, untimed. */
static int bd_check(int rows, int cols, long steps) {
    bs_spec sp = bs_spec_esys(rows, cols);
    bs_sample b;
    bd_tally t = {0, 0, 0, 0};
    long k, every = steps / 5 > 0 ? steps / 5 : 1;
    if (bs_build(&b, &sp)) { bs_free(&b); return 1; }
    for (k = 0; k < steps; k += every) {
        if (bd_run(&b, BD_DT_FRACTION * b.dt_crit, every, 0, &t) < 0) { bs_free(&b); return 1; }
        printf("# dem check: step %ld roof force %.6g %.6g, floor %.6g %.6g, bonds broken %ld\n", k + every,
               (double)b.wfx[1], (double)b.wfy[1], (double)b.wfx[0], (double)b.wfy[0], t.broken);
    }
    bs_free(&b);
    return 0;
}

int main(int argc, char **argv) {
    static const int nominal[4] = {1000, 10000, 100000, 1000000};
    static bd_case cases[4];
    int k, nc = 0, rows = 0, cols = 0, repeats = 0, check = 0;
    long steps = 0, max_n = 1000000;
    double min_time = 0.3;
    for (k = 1; k < argc; ++k) {
        if (!strcmp(argv[k], "--quick")) { min_time = 0.1; max_n = 100000; }
        else if (!strcmp(argv[k], "--check")) check = 1;
        else if (!strcmp(argv[k], "--max-n") && k + 1 < argc) max_n = atol(argv[++k]);
        else if (!strcmp(argv[k], "--rows") && k + 1 < argc) rows = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--cols") && k + 1 < argc) cols = atoi(argv[++k]);
        else if (!strcmp(argv[k], "--steps") && k + 1 < argc) steps = atol(argv[++k]);
        else if (!strcmp(argv[k], "--repeats") && k + 1 < argc) repeats = atoi(argv[++k]);
        else {
            fprintf(stderr, "usage: %s [--quick] [--max-n N] [--rows R --cols C [--steps S] [--repeats K] "
                            "[--check]]\n", argv[0]);
            return 2;
        }
    }
    if (repeats > BD_MAX_REPEATS) repeats = BD_MAX_REPEATS;
    bu_begin("dem");
    printf("# dem: bonded sealed hex sample 68:30 scaled, two plates at 0.01 m/s each, dt = %.2g dt_crit; "
           "timed: the stepping only; figures are medians\n", BD_DT_FRACTION);
    if (rows > 0 || cols > 0) { /* one given size */
        dem_hex h = dem_default_hex();
        int n = 0;
        h.rows = rows; h.cols = cols; h.radius = 1; h.periodic_x = 0;
        if (dem_hex_counts(&h, &n, NULL) != DEM_OK) { fprintf(stderr, "bad --rows / --cols\n"); return 2; }
        if (check) return bd_check(rows, cols, steps > 0 ? steps : 2000);
        snprintf(cases[0].name, sizeof cases[0].name, "dem_crush_N%d", n);
        cases[0].rows = rows; cases[0].cols = cols; cases[0].repeats = repeats > 0 ? repeats : 3;
        if (bd_cases(cases, 1, steps, min_time)) return 1;
        bu_end();
        return 0;
    }
    for (k = 0; k < 4 && nominal[k] <= max_n; ++k, ++nc) {
        double s = sqrt(nominal[k] / 2006.0);
        snprintf(cases[k].name, sizeof cases[k].name, "dem_crush_N%d", nominal[k]);
        cases[k].rows = (int)floor(68 * s + 0.5);
        cases[k].cols = (int)floor(30 * s + 0.5);
        cases[k].repeats = repeats > 0 ? repeats : nominal[k] <= 10000 ? 5 : 3;
    }
    if (bd_cases(cases, nc, steps, min_time)) return 1;
    if (nc > 0) {
        double lo = cases[0].ns_off, hi = lo, lo2 = cases[0].ns_on, hi2 = lo2;
        for (k = 1; k < nc; ++k) {
            if (cases[k].ns_off < lo) lo = cases[k].ns_off;
            if (cases[k].ns_off > hi) hi = cases[k].ns_off;
            if (cases[k].ns_on < lo2) lo2 = cases[k].ns_on;
            if (cases[k].ns_on > hi2) hi2 = cases[k].ns_on;
        }
        printf("# cost flatness (max / min of the median ns per particle-step over sizes): mechanics %.2f, "
               "with diffusion %.2f\n", hi / lo, hi2 / lo2);
        bu_report(hi / lo, "ratio", BU_NO_ROOFLINE, "dem_cost_flatness");
    }
    bu_end();
    return 0;
}
