/* dem3d_profile.c - dem_step3d alone on examples/crush3d's bonded core, for
   profilers (valgrind --tool=callgrind --toggle-collect=dem_step3d, perf
   record): no diffusion, no outputs; prints the CPU time per sphere-step of
   each repeat and a digest of the state, to compare builds bit for bit.
     cc -std=c99 -O2 -g -I. -Iexamples bench/dem3d_profile.c -o dem3d_profile -lm
     ./dem3d_profile [N STEPS REPEATS SPEED [FILE]]   (default 2000 200 1 0.05)
     valgrind --tool=callgrind --toggle-collect=dem_step3d ./dem3d_profile 2000 100 1
   N: spheres wanted (crush3d --n); SPEED: each platen, m/s (crush3d --speed;
   a fast one breaks bonds within the steps, for the digest); FILE: the
   packing kept there (written when missing, read when present: a large
   core packs once for many runs). The core is crush3d's with its default
   strengths and dt = 0.15 dt_crit. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "coaldiff.h"
#include "dem.h"
#include "support/geometry.h"
#include "support/progress.h"
#include "crush3d_scene.h"

static double dp_cpu(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* FNV-1a over the bytes of n reals */
static unsigned long long dp_hash(unsigned long long h, const void *v, size_t bytes) {
    const unsigned char *u = (const unsigned char *)v;
    size_t k;
    for (k = 0; k < bytes; ++k) { h ^= u[k]; h *= 1099511628211ULL; }
    return h;
}

/* The packing from FILE (1) or packed and written there (0); -1 on a failure. */
static int dp_packing(c3_scene *sc, const c3_params *o, const char *path) {
    FILE *f = fopen(path, "rb");
    int hdr[2], fail = 0;
    size_t n;
    if (!f) {
        if (c3_pack(sc, o) != DEM_OK || !(f = fopen(path, "wb"))) return -1;
        hdr[0] = sc->np; hdr[1] = sc->n_packed; n = (size_t)sc->np;
        fail |= fwrite(hdr, sizeof hdr, 1, f) != 1 || fwrite(sc->box, sizeof sc->box, 1, f) != 1;
        fail |= fwrite(&sc->cx, sizeof(double), 1, f) != 1 || fwrite(&sc->cy, sizeof(double), 1, f) != 1;
        fail |= fwrite(sc->x, sizeof(double), n, f) != n || fwrite(sc->y, sizeof(double), n, f) != n;
        fail |= fwrite(sc->z, sizeof(double), n, f) != n || fwrite(sc->rad, sizeof(double), n, f) != n;
        return fclose(f) != 0 || fail ? -1 : 0;
    }
    if (fread(hdr, sizeof hdr, 1, f) != 1 || hdr[0] < 1) { fclose(f); return -1; }
    sc->np = hdr[0]; sc->n_packed = hdr[1]; n = (size_t)sc->np;
    sc->x = (double *)c3_alloc(n, sizeof(double), &fail); sc->y = (double *)c3_alloc(n, sizeof(double), &fail);
    sc->z = (double *)c3_alloc(n, sizeof(double), &fail); sc->rad = (double *)c3_alloc(n, sizeof(double), &fail);
    fail |= fread(sc->box, sizeof sc->box, 1, f) != 1;
    fail |= fread(&sc->cx, sizeof(double), 1, f) != 1 || fread(&sc->cy, sizeof(double), 1, f) != 1;
    fail |= fread(sc->x, sizeof(double), n, f) != n || fread(sc->y, sizeof(double), n, f) != n;
    fail |= fread(sc->z, sizeof(double), n, f) != n || fread(sc->rad, sizeof(double), n, f) != n;
    fclose(f);
    return fail ? -1 : 1;
}

int main(int argc, char **argv) {
    c3_params o;
    c3_scene sc;
    long steps = argc > 2 ? atol(argv[2]) : 200, k;
    int reps = argc > 3 ? atoi(argv[3]) : 1, r, st = DEM_OK;
    unsigned long long h = 1469598103934665603ULL;
    double dt, t0, *v[19];
    size_t n, i;
    memset(&o, 0, sizeof o);
    o.n = argc > 1 ? atoi(argv[1]) : 2000; o.r_min = 0.5; o.r_max = 1; o.seed = 1;
    o.speed = argc > 4 ? atof(argv[4]) : 0.05; o.kn = 1e4;
    o.tensile = 20; o.shear = 12; o.spread = 0.3; o.damping = 0.7; o.dm = 2; o.facet = 0.5; o.name = "dem3d_profile";
    if (o.n < 50 || steps < 1 || reps < 1) {
        fprintf(stderr, "usage: dem3d_profile [N STEPS REPEATS SPEED] (at least 50, 1, 1)\n");
        return 2;
    }
    t0 = sup_now();
    if (argc > 5) {
        int got;
        memset(&sc, 0, sizeof sc);
        if ((got = dp_packing(&sc, &o, argv[5])) < 0 || c3_cells(&sc, &o) != CD_OK || c3_mechanics(&sc, &o) != DEM_OK) {
            fprintf(stderr, "dem3d_profile: cannot build the core from %s\n", argv[5]);
            c3_free(&sc);
            return 1;
        }
        if (got) printf("packing read from %s\n", argv[5]);
    } else if (c3_build(&sc, &o)) {
        c3_free(&sc);
        return 1;
    }
    printf("built %d spheres (%d packed, packing %.2f s, whole scene %.2f s wall)\n", sc.np, sc.n_packed,
           sc.pack_seconds, sup_now() - t0);
    if ((st = dem_prepare3d(&sc.s)) != DEM_OK) { fprintf(stderr, "dem_prepare3d: %s\n", dem_status_message(st)); return 1; }
    dem_critical_dt3d(&sc.s, &dt);
    dt *= 0.15;
    for (k = 0; k < 3 && st == DEM_OK; ++k) st = dem_step3d(&sc.s, dt);
    for (r = 0; r < reps && st == DEM_OK; ++r) {
        t0 = dp_cpu();
        for (k = 0; k < steps && st == DEM_OK; ++k) st = dem_step3d(&sc.s, dt);
        t0 = dp_cpu() - t0;
        printf("repeat %d: %.1f ns per sphere-step (CPU time)\n", r, t0 / (double)steps / sc.np * 1e9);
    }
    if (st != DEM_OK) { fprintf(stderr, "dem_step3d: %s\n", dem_status_message(st)); c3_free(&sc); return 1; }
    n = (size_t)sc.np;
    v[0] = sc.x; v[1] = sc.y; v[2] = sc.z; v[3] = sc.vx; v[4] = sc.vy; v[5] = sc.vz; v[6] = sc.qw; v[7] = sc.qx;
    v[8] = sc.qy; v[9] = sc.qz; v[10] = sc.wx; v[11] = sc.wy; v[12] = sc.wz; v[13] = sc.fx; v[14] = sc.fy;
    v[15] = sc.fz; v[16] = sc.tx; v[17] = sc.ty; v[18] = sc.tz;
    for (i = 0; i < 19; ++i) h = dp_hash(h, v[i], n * sizeof(double));
    h = dp_hash(h, sc.broken, (size_t)sc.nb);
    h = dp_hash(h, sc.utx, (size_t)sc.s.c.n * sizeof(double)); h = dp_hash(h, sc.uty, (size_t)sc.s.c.n * sizeof(double));
    h = dp_hash(h, sc.utz, (size_t)sc.s.c.n * sizeof(double));
    h = dp_hash(h, sc.wfz, sizeof sc.wfz);
    printf("n = %d, bonds = %d, list = %d, touching %d, rebuilds %ld, bonds broken %ld; digest %016llx\n", sc.np, sc.nb,
           sc.s.c.n, sc.s.n_touching, sc.s.rebuilds, sc.s.n_broken_total, h);
    c3_free(&sc);
    return 0;
}
