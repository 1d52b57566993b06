/* crush3d.c - a bonded cylindrical coal core crushed between two platens
   while gas desorbs from every opened face: the paper's Figure 6 in 3D.

   THE CORE (examples/crush3d_scene.h)
   A random dense polydisperse packing (dem_random_pack3d: radii uniform in
   [--r-min, --r-max] = [0.5, 1] m, jammed, frictionless, overlaps about
   1e-3 r_mean) in a box L x L x 2L, cut to the cylinder of the centres at
   least r_max from the box's sides (dem_cut_cylinder3d; the loose layers at
   the side walls go), diameter : height = 1 : 2 as a laboratory uniaxial
   compression core. The ends are not cut: they keep the packer's flat wall
   layers, as a core's ends are ground flat, and the platens start on them
   (on the lowest and the highest sphere, the rest of the layer within the
   packer's overlaps, ~1e-3 r_mean): some 40% of (R / r_mean)^2 spheres touch
   each platen from t = 0. (Cut ends are rough by ~r_max - r_min; platens
   started on them rest on 1 to 3 protruding spheres, and the test is an
   indentation at the ends, not a compression of the core.) --n sets the
   spheres wanted in the core (about: the box is sized from the packing
   fraction 0.62).
   Random, not FCC: a lattice core has planes of weakness along its
   close-packed directions, so it breaks along the lattice, not as rock does.
   Its Laguerre cells (coaldiff.h, the radii as powers) clipped by the core's
   outline: the cylinder one radius outside the outermost centres (the 2D
   scene's rule: its box lies one radius outside the outermost centres), a
   polygon of sides --facet mean radii long, between the planes one radius
   below the lowest and above the highest centre, where the platens start.
   Every pair whose cells share a face of area > 0 is bonded (dem.h's
   rotational bond of Wang et al. 2006, at its present length and
   orientation): the core is cemented across every face of its cells, as the
   2D hexagonal sample, whose every face is a bond. So every face is either
   an intact bond (gas passes, D_m A / d) or open (gas leaves, D_m A / h), and
   none is neither. (A jammed packing touches on ~6 neighbours, its cells have
   ~14 faces: bonding the touching pairs only would leave more than half the
   faces open from the start, a core that is crushed before it is loaded.)

   THE CORE FROM A FILE (--geometry FILE, support/geometry.h): coaldiff's
   geometry format with "dimension 3" (what --write-geometry writes) or a
   GenGeo / Esys-Particle "LSMGeometry" file with "Dimension 3D"
   (MNTable3D.write(name, 1)): its spheres, in file order, in place of the
   packing (--n, --r-min, --r-max unused; --seed still draws the bond
   strengths). The core's axis is parallel to z, through the point of the
   file's comment line "# axis X Y" (--write-geometry writes one) or else
   through the middle of the spheres' extents in x and y. Its section is a
   rectangle when the extents' area is below 0.9 pi R^2 (R: the outermost
   sphere's rho + r; a circle's extents give 4 / pi of it, a rectangle's at
   most 2 / pi), GenGeo's boxes: the outline is then the box of the extents
   and the stress the platen force over its area; else a circle, and the
   outline the packed core's, the polygon about the axis through the
   outermost sphere. In each of 16 sectors about the axis some sphere must
   reach 0.6 of the way to that outline. The platens start on the lowest and
   the highest sphere, as for the packed core. Bonds: the file's when it lists
   any (GenGeo's generateBonds: the touching pairs), each on the face its
   two cells share, and every face with no bond across it is open to the
   outside from the start (D_m A / h on each side: the cells rule above;
   a GenGeo packing's touching pairs give a sphere about 4.4 bonds on its
   12 to 14 faces, so its core desorbs as a crushed one from t = 0: give
   the file with "BeginConnect 0" for a bond on every face); a file with
   no bonds gets one per Laguerre face, as the packed core.
   So --write-geometry, then --geometry of that file, runs the packed core
   again, every output file byte for byte (tests/test_crush3d_io.sh).
   Refused (exit 2, one sentence naming the file): a file geometry.h
   refuses (its line and reason: a NaN, infinite or non-positive radius, a
   bad count, a duplicate bond, ...), a 2D file, fewer than 50 spheres,
   fewer than 3 spheres within 0.01 r_mean of the lowest bottom or of the
   highest top (not a core: a platen needs three to rest on, and a core's
   ends are flat), a sector of the section reached below 0.6, a bond
   whose spheres' cells share no face (not neighbours), a malformed
   "# axis" line, cells the outline cannot build (a sphere inside
   another's cell, ...).

   STOP AND RESUME (crush_ckpt.h, crush3d_restart.h): --checkpoint-every
   T writes the whole state to OUT/crush3d.ckpt (--checkpoint-file) every T
   of simulated time, --stop-at T writes it and stops (status 0), SIGINT or
   SIGTERM write it at the next step and stop (status 130 or 143); --restart
   FILE with the same options (compared line by line, the geometry file's
   length and CRC-32 among them) and the same --out resumes, and every
   output file ends byte for byte as the uninterrupted run's
   (tests/test_crush3d_io.sh). The checkpoint holds every array of the DEM
   and of both diffusion systems, support/dem_state3d.h's block of the 3D
   system (the Verlet list's reference positions and the counters), the
   record (the series, the snapshots, the VTK frame count and times, the
   worst budget errors) and the CSV's length and CRC-32; a damaged,
   truncated or foreign checkpoint, other options or a changed CSV are
   refused (exit 1) with the reason, the outputs left as they were.

   UNITS AND MECHANICS: SI, spheres of density 1 kg/m^3 (m = 4/3 pi r^3,
   I = 2/5 m r^2). Bonds kn = --kn (1e4 N/m), ks = 0.2 kn, kt = kb = 0.2 kn
   r_mean^2, lambda = 1, strengths (Potyondy-Cundall with moments, dem.h)
   --tensile and --shear, each bond's factor uniform in [1 - spread,
   1 + spread). Contacts kn, kt = 0.25 kn, restitution 0.5, friction 0.5
   (platens 0.5), local damping 0.7, skin 0.2 r_mean. The platens (dem.h
   plane walls, DEM_WALL_VELOCITY) move at --speed each. The wave speed is
   that of the packed core, c = sqrt(C33 / rho): C33 the affine estimate of
   its axial modulus from its bonds, (1/V) sum [kn d^2 n_z^4 + ks (r_i +
   r_j)^2 n_z^2 (1 - n_z^2)] over the outline's volume V = pi R^2 h0
   (1.09e4 Pa at 388 spheres, 1.39e4 Pa at 10,070, kn = 1e4 N/m), rho the
   spheres' mass over V (0.40 and 0.55 kg/m^3: the outline's margin weighs
   less in the larger core), c = 164 and 158 m/s. The affine modulus bounds
   the stiffness from above; the interior's measured modulus (the stress
   over the gauge strain of two bands of spheres at h0/4 and 3 h0/4, secant
   at half the peak) is 9.7e3 Pa at 388 spheres and 1.21e4 Pa at 10,070, the
   platens' 6.6e3 and 1.04e4 Pa (the end layers' seating). The loading is
   refused above 1e-3 c (~0.16 m/s): the defaults' 0.05 m/s is 3.2e-4 c,
   and the dynamic stress rho c v ~ 4.4 Pa is under a quarter of the
   tensile strength and under a tenth of the peak.

   THE DEFAULTS AND HOW THEY WERE CHOSEN. 10,000 spheres, platens at 0.05
   m/s each, t_end 10 s, bond strengths tensile 20 Pa and shear 12 Pa
   (spread 0.3), D_m = 2 m^2/s. The strengths follow from a failure strain
   eps_f = 1% (coal cores in uniaxial compression fail at axial strains of
   order 1%) in the affine picture of the bonded network: under an axial
   strain eps the lateral strain is nu eps, nu = (kn - ks) / (4 kn + ks) =
   0.19 (the affine Poisson ratio at ks = 0.2 kn), so a bond across the axis
   of length d = 2 r_mean stretches by nu eps d, sigma = kn nu eps d / A with
   A = pi lambda^2 <min(r_i, r_j)^2> = 1.44 m^2: tensile = kn nu eps_f d / A
   = 19.8 Pa -> 20 Pa; a bond at 45 degrees shears by (1 + nu) eps d / 2,
   tau = ks (1 + nu) eps d / (2 A): shear = 12.4 Pa -> 12 Pa. The random
   network's force chains load some bonds several times the affine mean, so
   the first bonds break well before eps_f and the peak comes at or before
   it (388 spheres: first breaks at platen strain 0.3%, peak 41 Pa at platen
   strain 0.70%, gauge strain 0.50%; 10,070 spheres: peak 62.5 Pa at platen
   strain 0.62%, gauge strain 0.49%). t_end: the platens must travel past
   the peak, to about 1.7 eps_f: 2 v t_end / h0 = 1.77% at h0 = 56.6 m gives
   t_end = 10 s at the quasi-static v = 0.05 m/s (3.2e-4 c). The steps grow as
   the height (n^(1/3)) and the work as n^(4/3): 20,000 spheres (~72 m tall)
   need t_end ~12 s, 21,000 steps of ~1.2 us per sphere (one core), ~8
   minutes. 10,000 spheres take ~17,500 steps, a few minutes; --n 20000
   --t-end 12 runs the larger core.
   The packing's own cost (dem_random_pack3d, ~1.9 x n spheres packed to
   keep n) is about 1 minute at n = 20,000 on an idle core.

   DIFFUSION (coaldiff.h): c = 1 in every cell at t = 0, cell volumes as
   measures, g = D_m A / d per intact bond (cd_cells_links), the outer
   surface open through its boundary faces, D_m A_b / h_b to c = 0
   (cd_cells_boundary; the ends against the platens too, the platens not
   being gas-tight, as in 2D), and a bond that breaks opens its face on both
   sides, D_m A / h_i and D_m A / h_j (cd_cells_opening, cd_open_links).
   cd_advance(CD_EULER) after every mechanical step. The reference: the same
   core unloaded (only the outer surface desorbs), stepped alongside.

   CHECKS: every number against the range --help prints; --r-min <= --r-max;
   the platens' travel 2 v t_end <= a quarter of the core's height (before
   the packing from the packer's box, after it from the core); the platen
   speed <= 1e-3 c (after the packing, c from the core's bonds); at most
   1000 VTK frames and 1e6 CSV rows asked, and at most 1001 frames (the
   first and the last included) and 1e6 + 2 rows once the intervals are
   rounded to whole steps; the work (steps x
   spheres) at most 2e9 and --n at most 1e5 unless --force; a --geometry
   file as above. A refusal is one sentence on
   stderr, exit 2. held + released = initial is checked at every CSV row
   (relative 1e-12), and exceeding it fails the run (exit 1).

   OUTPUTS (in --out, default out/)
     crush3d_gas.csv      t,held,released,broken_bonds,platen_force,platen_gap
                          (held, released: amounts in m^3 of cell volume x
                          concentration; platen_force: mean of the two
                          platens' compressive forces, N; platen_gap: m)
     crush3d_stress_strain.svg  platen force / (pi R^2) against (h0 - gap) / h0
                          and against the interior gauge strain: the mean
                          z displacement of the spheres within r_mean of
                          h0/4 and of 3 h0/4, their difference over h0/2
     crush3d_desorption.svg     released / initial, crushed and reference, and
                          the broken fraction of the bonds, against t
     crush3d_slices.png   the axial slice y = axis at three times: spheres
                          cut by it coloured by concentration, broken bonds
                          near it white
     crush3d_particles_NNNN.vtu, crush3d_bonds_NNNN.vtu, crush3d.pvd  VTK XML
                          every --vtk-every (rounded to a whole number of
                          CSV intervals, so that each frame has its CSV row)
                          (support/vtk.h): spheres as points (radius,
                          concentration, cell_volume, intact_bonds, exposed, velocity,
                          angular_velocity, force), bonds as VTK_LINE cells
                          (intact, strength, face_area)
     crush3d.ckpt         the checkpoint, with --checkpoint-every or --stop-at
   Run with --help for the options. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../coaldiff.h"
#include "../dem.h"
#include "support/checkpoint.h"
#include "support/cli.h"
#include "support/dem_state3d.h"
#include "support/fs.h"
#include "support/geometry.h"
#include "support/png.h"
#include "support/progress.h"
#include "support/svg.h"
#include "support/vtk.h"

#define PI 3.14159265358979323846
#define N_SNAP 3
#define MAX_FRAMES 1001
#define C3_WORK_LIMIT 2e9

#include "crush3d_scene.h"
#include "crush3d_run.h"
#include "crush3d_restart.h"

typedef struct run3d {
    c3_params p;
    double t_end, dt_frac, csv_every, vtk_every;
    const char *out, *write_geometry;
    int force;
    long n_steps, csv_steps, vtk_steps; /* steps, and steps between CSV rows and VTK frames */
    double dt;
    double modulus, rho, wave;   /* affine C33 (Pa), mass over the outline's volume, sqrt(C33 / rho) */
    double t_mech, t_diff;   /* wall seconds in dem_step3d and in the diffusion */
    double cpu_mech, cpu_diff; /* CPU seconds in dem_step3d and in the diffusion (clock()) */
} run3d;

/* One slice snapshot: the spheres near the plane y = axis. */
typedef struct snap3d {
    double t, gap_lo, gap_hi;
    int n, nb, taken;
    double *x, *z, *rc, *c;   /* centre, radius of the cut circle, concentration */
    double *bx0, *bz0, *bx1, *bz1; /* broken bonds' crack marks */
} snap3d;

typedef struct record3d {
    FILE *csv;
    char csv_path[1024];
    int rows, cap, frame;
    double *t, *rel, *rel_ref, *brk, *stress, *strain, *gauge;
    /* the interior gauge: two bands of spheres about h0/4 and 3 h0/4 */
    int *band[2], nband[2];
    double *band_z0[2], band_dz;
    double vtk_t[MAX_FRAMES];
    double worst, worst_ref;
    long broken_total;
    snap3d snap[N_SNAP];
} record3d;

/* The option checks that involve more than one option. 0 or 2. */
static int check_run(const run3d *r) {
    const char *n = r->p.name;
    double h_est = c3_height_estimate(&r->p);
    if (!(r->p.r_min <= r->p.r_max)) {
        fprintf(stderr, "%s: --r-min %g is above --r-max %g\n", n, r->p.r_min, r->p.r_max);
        return 2;
    }
    if (r->p.n > 100000 && !r->force && !(r->p.geometry && *r->p.geometry)) {
        fprintf(stderr, "%s: --n %d: packing more than 1e5 spheres takes more than ten minutes (the packing's cost "
                "grows slightly faster than n; --force runs it anyway)\n", n, r->p.n);
        return 2;
    }
    /* before the packing, from the packer's box (the height within a few %; a
       file's core is checked once it is read, in plan_run) */
    if (!(r->p.geometry && *r->p.geometry) && !(2 * r->p.speed * r->t_end <= 0.25 * h_est)) {
        fprintf(stderr, "%s: --speed %g with --t-end %g closes the platens by %.4g m, more than a quarter of the "
                "core's height (about %.4g m)\n", n, r->p.speed, r->t_end, 2 * r->p.speed * r->t_end, h_est);
        return 2;
    }
    if (!(r->t_end / r->vtk_every <= 1000)) {
        fprintf(stderr, "%s: --t-end %g with --vtk-every %g asks for %.3g VTK frames (at most 1000)\n", n, r->t_end,
                r->vtk_every, r->t_end / r->vtk_every);
        return 2;
    }
    if (!(r->t_end / r->csv_every <= 1e6)) {
        fprintf(stderr, "%s: --t-end %g with --csv-every %g asks for %.3g CSV rows (at most 1e6)\n", n, r->t_end,
                r->csv_every, r->t_end / r->csv_every);
        return 2;
    }
    return 0;
}

/* The step and the work, once the core is built. 0, 1 or 2. */
static int plan_run(run3d *r, const c3_scene *sc) {
    const char *n = r->p.name;
    double dt_crit, steps, work, frames, rows;
    int st;
    r->modulus = c3_affine_modulus(sc, &r->rho);
    r->wave = sqrt(r->modulus / r->rho);
    if (!(r->p.speed <= 1e-3 * r->wave)) {
        fprintf(stderr, "%s: --speed %g is %.3g x the wave speed %.4g m/s of this core (affine modulus %.4g Pa, "
                "density %.4g kg/m^3); the loading must be quasi-static (--speed <= 1e-3 x the wave speed, "
                "%.4g m/s)\n", n, r->p.speed, r->p.speed / r->wave, r->wave, r->modulus, r->rho, 1e-3 * r->wave);
        return 2;
    }
    if (!(2 * r->p.speed * r->t_end <= 0.25 * sc->h0)) {
        fprintf(stderr, "%s: --speed %g with --t-end %g closes the platens by %.4g m, more than a quarter of the "
                "core's height %.4f m\n", n, r->p.speed, r->t_end, 2 * r->p.speed * r->t_end, sc->h0);
        return 2;
    }
    if ((st = dem_critical_dt3d(&sc->s, &dt_crit)) != DEM_OK) {
        fprintf(stderr, "%s: %s\n", n, dem_status_message(st));
        return 1;
    }
    steps = ceil(r->t_end / (r->dt_frac * dt_crit) - 1e-9);
    work = steps * sc->np;
    if (!(work <= C3_WORK_LIMIT) && !r->force) {
        fprintf(stderr, "%s: --t-end %g with --dt-frac %g of dt_crit %.5g asks for %.3g steps of %d spheres, %.3g "
                "sphere steps, above the limit of %.3g (--force runs it anyway)\n", n, r->t_end, r->dt_frac,
                dt_crit, steps, sc->np, work, C3_WORK_LIMIT);
        return 2;
    }
    if (!(steps <= 1e12)) {
        fprintf(stderr, "%s: %.3g steps, more than can be counted\n", n, steps);
        return 2;
    }
    r->n_steps = steps < 1 ? 1 : (long)steps;
    r->dt = r->t_end / (double)r->n_steps;
    /* CSV rows every whole number of steps; a VTK frame at a CSV row, every
       whole number of CSV intervals */
    r->csv_steps = (long)floor(r->csv_every / r->dt + 0.5);
    if (r->csv_steps < 1) r->csv_steps = 1;
    r->vtk_steps = r->csv_steps * (long)floor(r->vtk_every / r->csv_every + 0.5);
    if (r->vtk_steps < r->csv_steps) r->vtk_steps = r->csv_steps;
    frames = (double)(r->n_steps / r->vtk_steps) + 2; /* frame 0 and the last state */
    rows = (double)(r->n_steps / r->csv_steps) + 2;
    if (!(frames <= MAX_FRAMES)) {
        fprintf(stderr, "%s: --t-end %g with --vtk-every %g, rounded to %ld steps of %.5g s, gives %.0f VTK frames "
                "with the first and the last (at most %d)\n", n, r->t_end, r->vtk_every, r->vtk_steps, r->dt, frames,
                MAX_FRAMES);
        return 2;
    }
    if (!(rows <= 1e6 + 2)) {
        fprintf(stderr, "%s: --t-end %g with --csv-every %g, rounded to %ld steps of %.5g s, gives %.0f CSV rows "
                "(at most 1e6)\n", n, r->t_end, r->csv_every, r->csv_steps, r->dt, rows);
        return 2;
    }
    return 0;
}

/* ---- recording --------------------------------------------------------------------- */

/* The record, sized after plan_run's rounding: a row every r->csv_steps
   steps and the last state. The gauge bands: the spheres whose centres lie
   within r_mean of z_lo + h0/4 and z_lo + 3 h0/4. */
static int record_open(record3d *rec, const run3d *r, const c3_scene *sc, int resumed) {
    int n = (int)(r->n_steps / r->csv_steps) + 2, i, k;
    double rm = 0;
    memset(rec, 0, sizeof *rec);
    rec->cap = n;
    rec->gauge = calloc((size_t)n, sizeof(double));
    for (i = 0; i < sc->np; ++i) rm += sc->rad[i] / sc->np;
    for (k = 0; k < 2; ++k) {
        double zb = sc->z_lo + (0.25 + 0.5 * k) * sc->h0;
        rec->band[k] = calloc((size_t)sc->np, sizeof(int));
        rec->band_z0[k] = calloc((size_t)sc->np, sizeof(double));
        if (!rec->band[k] || !rec->band_z0[k]) { fprintf(stderr, "%s: out of memory\n", r->p.name); return 1; }
        for (i = 0; i < sc->np; ++i)
            if (fabs(sc->z[i] - zb) < rm) { rec->band_z0[k][rec->nband[k]] = sc->z[i]; rec->band[k][rec->nband[k]++] = i; }
    }
    rec->band_dz = 0.5 * sc->h0;
    if (!rec->gauge) { fprintf(stderr, "%s: out of memory\n", r->p.name); return 1; }
    rec->t = calloc((size_t)n, sizeof(double)); rec->rel = calloc((size_t)n, sizeof(double));
    rec->rel_ref = calloc((size_t)n, sizeof(double)); rec->brk = calloc((size_t)n, sizeof(double));
    rec->stress = calloc((size_t)n, sizeof(double)); rec->strain = calloc((size_t)n, sizeof(double));
    if (!rec->t || !rec->rel || !rec->rel_ref || !rec->brk || !rec->stress || !rec->strain) {
        fprintf(stderr, "%s: out of memory\n", r->p.name);
        return 1;
    }
    for (k = 0; k < N_SNAP; ++k) {
        snap3d *s = &rec->snap[k];
        size_t np = (size_t)sc->np, nb = (size_t)sc->nb + 1;
        s->x = calloc(np, sizeof(double)); s->z = calloc(np, sizeof(double));
        s->rc = calloc(np, sizeof(double)); s->c = calloc(np, sizeof(double));
        s->bx0 = calloc(nb, sizeof(double)); s->bz0 = calloc(nb, sizeof(double));
        s->bx1 = calloc(nb, sizeof(double)); s->bz1 = calloc(nb, sizeof(double));
        if (!s->x || !s->z || !s->rc || !s->c || !s->bx0 || !s->bz0 || !s->bx1 || !s->bz1) {
            fprintf(stderr, "%s: out of memory\n", r->p.name);
            return 1;
        }
    }
    snprintf(rec->csv_path, sizeof rec->csv_path, "%s/crush3d_gas.csv", r->out);
    if (resumed) return 0; /* c3_ckpt_load opens the CSV */
    if (!(rec->csv = fopen(rec->csv_path, "w"))) {
        fprintf(stderr, "%s: cannot write %s\n", r->p.name, rec->csv_path);
        return 1;
    }
    fprintf(rec->csv, "t,held,released,broken_bonds,platen_force,platen_gap\n");
    return 0;
}

static void snap_free(snap3d *s) {
    free(s->x); free(s->z); free(s->rc); free(s->c); free(s->bx0); free(s->bz0); free(s->bx1); free(s->bz1);
}

static void record_free(record3d *rec) {
    int k;
    if (rec->csv) fclose(rec->csv);
    free(rec->t); free(rec->rel); free(rec->rel_ref); free(rec->brk); free(rec->stress); free(rec->strain);
    free(rec->gauge);
    for (k = 0; k < 2; ++k) { free(rec->band[k]); free(rec->band_z0[k]); }
    for (k = 0; k < N_SNAP; ++k) snap_free(&rec->snap[k]);
}

/* The slice y = axis: every sphere it cuts (the cut circle's radius), every
   broken bond whose midpoint lies within r_mean of it (a mark across the
   bond's projection, r_mean long, at its midpoint). */
static int take_snap(snap3d *s, const c3_scene *sc, double t) {
    int i, k, n = 0, nb = 0;
    double rm = 0;
    for (i = 0; i < sc->np; ++i) rm += sc->rad[i] / sc->np;
    s->t = t; s->gap_lo = sc->wpz[0]; s->gap_hi = sc->wpz[1];
    s->taken = 1;
    for (i = 0; i < sc->np; ++i) {
        double dy = sc->y[i] - sc->cy;
        if (fabs(dy) >= sc->rad[i]) continue;
        s->x[n] = sc->x[i]; s->z[n] = sc->z[i]; s->rc[n] = sqrt(sc->rad[i] * sc->rad[i] - dy * dy); s->c[n] = sc->c[i];
        n++;
    }
    for (k = 0; k < sc->nb; ++k) {
        int a = sc->li[k], b = sc->lj[k];
        double my = 0.5 * (sc->y[a] + sc->y[b]) - sc->cy, mx, mz, dx, dz, d;
        if (!sc->broken[k] || fabs(my) > rm) continue;
        mx = 0.5 * (sc->x[a] + sc->x[b]); mz = 0.5 * (sc->z[a] + sc->z[b]);
        dx = sc->x[b] - sc->x[a]; dz = sc->z[b] - sc->z[a]; d = hypot(dx, dz);
        if (!(d > 0)) continue;
        s->bx0[nb] = mx + 0.5 * rm * dz / d; s->bz0[nb] = mz - 0.5 * rm * dx / d;
        s->bx1[nb] = mx - 0.5 * rm * dz / d; s->bz1[nb] = mz + 0.5 * rm * dx / d;
        nb++;
    }
    s->n = n; s->nb = nb;
    return 0;
}

/* The spheres within 1% of r_mean of platen w (0 lower, 1 upper). */
static int seated(const c3_scene *sc, int w) {
    int i, n = 0;
    double rm = 0, tol;
    for (i = 0; i < sc->np; ++i) rm += sc->rad[i] / sc->np;
    tol = 0.01 * rm;
    for (i = 0; i < sc->np; ++i)
        n += w == 0 ? sc->z[i] - sc->rad[i] < sc->wpz[0] + tol : sc->z[i] + sc->rad[i] > sc->wpz[1] - tol;
    return n;
}

/* The interior strain: the mean z displacement of the upper band less the
   lower band's, over their initial distance h0/2 (compression positive). */
static double gauge_strain(const record3d *rec, const c3_scene *sc) {
    double m[2] = {0, 0};
    int k, e;
    for (k = 0; k < 2; ++k) {
        for (e = 0; e < rec->nband[k]; ++e) m[k] += sc->z[rec->band[k][e]] - rec->band_z0[k][e];
        m[k] = rec->nband[k] ? m[k] / rec->nband[k] : 0;
    }
    return -(m[1] - m[0]) / rec->band_dz;
}

/* One CSV row (and the budget check), the plots' points, a VTK frame and a
   snapshot where due. Returns failures. */
static int record_state(record3d *rec, const run3d *r, c3_scene *sc, long step, int last) {
    double t = step * r->dt, held, rel, err, err_ref, f, gap;
    long csv_every = r->csv_steps, vtk_every = r->vtk_steps;
    cd_stats a, b;
    int failures = 0, k;
    if (step % csv_every == 0 || last) {
        if (cd_get_stats(&sc->d, &a) != CD_OK || cd_get_stats(&sc->dref, &b) != CD_OK) return 1;
        held = a.held; rel = a.released;
        err = fabs(held + rel - sc->held0) / sc->held0;
        err_ref = fabs(b.held + b.released - sc->held0) / sc->held0;
        if (!(err <= rec->worst)) rec->worst = err;
        if (!(err_ref <= rec->worst_ref)) rec->worst_ref = err_ref;
        f = c3_platen_force(sc); gap = c3_platen_gap(sc);
        fprintf(rec->csv, "%.10g,%.17g,%.17g,%ld,%.10g,%.10g\n", t, held, rel, rec->broken_total, f, gap);
        if (rec->rows < rec->cap) {
            int m = rec->rows++;
            rec->t[m] = t; rec->rel[m] = rel / sc->held0; rec->rel_ref[m] = b.released / sc->held0;
            rec->brk[m] = (double)rec->broken_total / sc->nb;
            rec->stress[m] = f / sc->area; rec->strain[m] = (sc->h0 - gap) / sc->h0;
            rec->gauge[m] = gauge_strain(rec, sc);
        }
    }
    if ((step % vtk_every == 0 || last) && rec->frame < MAX_FRAMES) {
        rec->vtk_t[rec->frame] = t;
        failures += c3_write_vtu(sc, r->out, "crush3d", rec->frame, t, 0, NULL);
        rec->frame++;
    }
    for (k = 0; k < N_SNAP; ++k) {
        long at = (long)floor((k + 1) * r->n_steps / (double)N_SNAP + 0.5);
        if (step == at && !rec->snap[k].taken) failures += take_snap(&rec->snap[k], sc, t);
    }
    return failures;
}

/* ---- checkpoints (crush_ckpt.h, crush3d_restart.h) ------------------------------ */

/* Everything a checkpoint holds: the scene's parts and the record's. */
typedef struct ckpt3d {
    crush_ckpt_part part[CRUSH_CKPT_MAX_PARTS];
    int n;
    long ints[3];                 /* rows, frame, broken_total */
    double reals[2];              /* worst, worst_ref */
    double snap_reals[N_SNAP][3]; /* t, gap_lo, gap_hi */
    int snap_ints[N_SNAP][3];     /* n, nb, taken */
    double scal[C3_CKPT_SCALARS];
    char opts[4096];
} ckpt3d;

/* The options a run's state depends on, one "name = value" line each: a
   checkpoint holds them and a resumed run must have the same. */
static void ckpt_options(char *buf, size_t cap, const run3d *r, const c3_scene *sc) {
    char geo[1200];
    if (r->p.geometry && *r->p.geometry)
        snprintf(geo, sizeof geo, "%s (%ld bytes, CRC-32 %08lx)", r->p.geometry, sc->file_bytes, sc->file_crc);
    else
        snprintf(geo, sizeof geo, "(packed)");
    snprintf(buf, cap,
             "geometry = %s\nn = %d\nr_min = %.17g\nr_max = %.17g\nseed = %d\nspeed = %.17g\nkn = %.17g\n"
             "tensile = %.17g\nshear = %.17g\nspread = %.17g\ndamping = %.17g\ndm = %.17g\nfacet = %.17g\n"
             "t_end = %.17g\ndt_frac = %.17g\ncsv_every = %.17g\nvtk_every = %.17g\nspheres = %d\nbonds = %d\n"
             "n_steps = %ld\ndt = %.17g\n",
             geo, r->p.n, r->p.r_min, r->p.r_max, r->p.seed, r->p.speed, r->p.kn, r->p.tensile, r->p.shear,
             r->p.spread, r->p.damping, r->p.dm, r->p.facet, r->t_end, r->dt_frac, r->csv_every, r->vtk_every, sc->np,
             sc->nb, r->n_steps, r->dt);
}

static void ckpt_parts(ckpt3d *cs, const run3d *r, c3_scene *sc, record3d *rec) {
    static const char *const names[N_SNAP][10] = {
        {"rec.snap0.reals", "rec.snap0.ints", "rec.snap0.x", "rec.snap0.z", "rec.snap0.rc", "rec.snap0.c",
         "rec.snap0.bx0", "rec.snap0.bz0", "rec.snap0.bx1", "rec.snap0.bz1"},
        {"rec.snap1.reals", "rec.snap1.ints", "rec.snap1.x", "rec.snap1.z", "rec.snap1.rc", "rec.snap1.c",
         "rec.snap1.bx0", "rec.snap1.bz0", "rec.snap1.bx1", "rec.snap1.bz1"},
        {"rec.snap2.reals", "rec.snap2.ints", "rec.snap2.x", "rec.snap2.z", "rec.snap2.rc", "rec.snap2.c",
         "rec.snap2.bx0", "rec.snap2.bz0", "rec.snap2.bx1", "rec.snap2.bz1"}};
    size_t np = (size_t)sc->np, nb = (size_t)sc->nb + 1, cap = (size_t)rec->cap, D = sizeof(double);
    int k;
    cs->n = 0;
    ckpt_options(cs->opts, sizeof cs->opts, r, sc);
    c3_ckpt_scene_parts(sc, cs->part, &cs->n, cs->scal);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.ints", cs->ints, sizeof cs->ints);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.reals", cs->reals, sizeof cs->reals);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.vtk_t", rec->vtk_t, sizeof rec->vtk_t);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.t", rec->t, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.rel", rec->rel, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.rel_ref", rec->rel_ref, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.brk", rec->brk, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.stress", rec->stress, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.strain", rec->strain, D * cap);
    crush_ckpt_part_add(cs->part, &cs->n, "rec.gauge", rec->gauge, D * cap);
    for (k = 0; k < N_SNAP; ++k) {
        snap3d *sn = &rec->snap[k];
        crush_ckpt_part_add(cs->part, &cs->n, names[k][0], cs->snap_reals[k], sizeof cs->snap_reals[k]);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][1], cs->snap_ints[k], sizeof cs->snap_ints[k]);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][2], sn->x, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][3], sn->z, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][4], sn->rc, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][5], sn->c, D * np);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][6], sn->bx0, D * nb);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][7], sn->bz0, D * nb);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][8], sn->bx1, D * nb);
        crush_ckpt_part_add(cs->part, &cs->n, names[k][9], sn->bz1, D * nb);
    }
}

/* The record's scalars into (save = 1) or out of (save = 0) the checkpoint's
   copies. 0, or 1 when a restored count is out of range. */
static int ckpt_record(ckpt3d *cs, record3d *rec, const c3_scene *sc, int save) {
    int k;
    if (save) {
        cs->ints[0] = rec->rows; cs->ints[1] = rec->frame; cs->ints[2] = rec->broken_total;
        cs->reals[0] = rec->worst; cs->reals[1] = rec->worst_ref;
    } else {
        if (cs->ints[0] < 0 || cs->ints[0] > rec->cap || cs->ints[1] < 0 || cs->ints[1] > MAX_FRAMES ||
            cs->ints[2] < 0 || cs->ints[2] > sc->nb)
            return 1;
        rec->rows = (int)cs->ints[0]; rec->frame = (int)cs->ints[1]; rec->broken_total = cs->ints[2];
        rec->worst = cs->reals[0]; rec->worst_ref = cs->reals[1];
    }
    for (k = 0; k < N_SNAP; ++k) {
        snap3d *sn = &rec->snap[k];
        if (save) {
            cs->snap_reals[k][0] = sn->t; cs->snap_reals[k][1] = sn->gap_lo; cs->snap_reals[k][2] = sn->gap_hi;
            cs->snap_ints[k][0] = sn->n; cs->snap_ints[k][1] = sn->nb; cs->snap_ints[k][2] = sn->taken;
        } else {
            if (cs->snap_ints[k][0] < 0 || cs->snap_ints[k][0] > sc->np || cs->snap_ints[k][1] < 0 ||
                cs->snap_ints[k][1] > sc->nb)
                return 1;
            sn->t = cs->snap_reals[k][0]; sn->gap_lo = cs->snap_reals[k][1]; sn->gap_hi = cs->snap_reals[k][2];
            sn->n = cs->snap_ints[k][0]; sn->nb = cs->snap_ints[k][1]; sn->taken = cs->snap_ints[k][2] != 0;
        }
    }
    return 0;
}

/* The run from step *steps_done (0, or a resumed run's step, whose outputs
   are written already): outputs, a checkpoint where one is due, one
   mechanical step, the breaks, one diffusion step of each system. *stopped:
   1 when the run stopped at a checkpoint (-1: the stopping checkpoint
   failed). Returns failures. */
static int run(c3_scene *sc, run3d *r, record3d *rec, long *steps_done, crush_ckpt *ck, ckpt3d *cs, int *stopped) {
    sup_progress prog;
    long step, start = *steps_done;
    int st = DEM_OK, k, failures = 0, stop = 0;
    double t0, t1;
    clock_t c0, c1;
    sup_progress_start(&prog, "crush3d", (double)r->n_steps);
    for (step = start;; ++step) {
        int last = step >= r->n_steps;
        if (step > start || start == 0) failures += record_state(rec, r, sc, step, last);
        if (last) break;
        if (step > start && crush_ckpt_due(ck, step * r->dt, r->dt, &stop)) {
            c3_ckpt_scene_scalars(sc, cs->scal);
            ckpt_record(cs, rec, sc, 1);
            if (c3_ckpt_save(ck, "crush3d", cs->opts, cs->part, cs->n, rec->csv, rec->csv_path, step, step * r->dt,
                             &sc->s)) {
                failures++; /* a periodic one: the run goes on, and fails at the end */
                if (stop) { *stopped = -1; break; }
            } else if (stop) {
                *stopped = 1;
                break;
            }
        }
        t0 = sup_now();
        c0 = clock();
        if ((st = dem_step3d(&sc->s, r->dt)) != DEM_OK) {
            fprintf(stderr, "crush3d: step %ld: %s\n", step, dem_status_message(st));
            break;
        }
        c1 = clock();
        r->cpu_mech += (double)(c1 - c0) / CLOCKS_PER_SEC;
        t1 = sup_now();
        r->t_mech += t1 - t0;
        if ((k = c3_break_bonds(sc, &r->p)) < 0) { st = 1; break; }
        rec->broken_total += k;
        if ((st = cd_advance(&sc->d, CD_EULER, r->dt)) != CD_OK || (st = cd_advance(&sc->dref, CD_EULER, r->dt)) != CD_OK) {
            fprintf(stderr, "crush3d: diffusion at step %ld: %s\n", step, cd_status_message(st));
            break;
        }
        r->t_diff += sup_now() - t1;
        r->cpu_diff += (double)(clock() - c1) / CLOCKS_PER_SEC;
        if (step % 32 == 0) sup_progress_update(&prog, (double)step);
    }
    sup_progress_end(&prog);
    *steps_done = step;
    return failures + (st != 0);
}

/* ---- figures ---------------------------------------------------------------------- */

static int write_plot(sup_plot *p, const char *dir, const char *name) {
    char path[1024];
    int st;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    st = sup_plot_write(p, path);
    if (st) fprintf(stderr, "crush3d: cannot write %s\n", path);
    sup_plot_free(p);
    return st ? 1 : 0;
}

static int write_plots(const record3d *rec, const run3d *r, const c3_scene *sc) {
    sup_plot p;
    int s, failures = 0;
    sup_plot_init(&p, "Crushed core (3D): platen stress against strain",
                  "strain: platen displacement / initial height, or interior gauge (-)",
                  sc->box_core ? "stress = platen force / section area (Pa)" : "stress = platen force / (pi R^2) (Pa)");
    sup_plot_line(&p, rec->rows, rec->strain, rec->stress, sup_palette(0), "against the platens' strain");
    s = sup_plot_line(&p, rec->rows, rec->gauge, rec->stress, sup_palette(3),
                      "against the interior gauge strain (bands at h/4, 3h/4)");
    if (s >= 0) p.series[s].dash = SUP_DASHED;
    p.xmin = 0; p.ymin = 0;
    p.legend = SUP_LEGEND_TOP_LEFT;
    failures += write_plot(&p, r->out, "crush3d_stress_strain.svg");
    sup_plot_init(&p, "Desorption (3D): crushed core against the same core unloaded", "t (s)",
                  "released / initial amount (-)");
    sup_plot_line(&p, rec->rows, rec->t, rec->rel, sup_palette(3), "crushed (platens moving)");
    s = sup_plot_line(&p, rec->rows, rec->t, rec->rel_ref, sup_palette(0), "reference (platens still)");
    if (s >= 0) p.series[s].dash = SUP_DASHED;
    s = sup_plot_line(&p, rec->rows, rec->t, rec->brk, "#555555", "broken bonds / all bonds (crushed)");
    if (s >= 0) p.series[s].dash = SUP_DOTTED;
    p.xmin = 0; p.xmax = r->t_end; p.ymin = 0; p.ymax = 1;
    p.legend = SUP_LEGEND_TOP_LEFT;
    failures += write_plot(&p, r->out, "crush3d_desorption.svg");
    return failures;
}

/* The three slices side by side. */
static int write_slices(const record3d *rec, const c3_scene *sc, const char *dir) {
    double R = sc->radius, x_lo = sc->cx - R - 2, x_hi = sc->cx + R + 2, z_lo = sc->z_lo - 2, z_hi = sc->z_hi + 2;
    double scale = 700.0 / (z_hi - z_lo), margin = 20, bar = 110;
    int panel_w = (int)((x_hi - x_lo) * scale), panel_h = (int)((z_hi - z_lo) * scale);
    int w = (int)(N_SNAP * (panel_w + margin) + margin + bar), h = panel_h + 60, k, i;
    sup_image im = sup_image_alloc(w, h);
    char label[96];
    if (!im.rgb) { fprintf(stderr, "crush3d: out of memory for crush3d_slices.png\n"); return 1; }
    sup_fill(&im, 255, 255, 255);
    for (k = 0; k < N_SNAP; ++k) {
        const snap3d *s = &rec->snap[k];
        double ox = margin + k * (panel_w + margin), oy = 40;
        if (!s->taken) continue;
#define PX(xx) (ox + ((xx) - x_lo) * scale)
#define PY(zz) (oy + (z_hi - (zz)) * scale)
        snprintf(label, sizeof label, "t = %.3g s (%d broken near)", s->t, s->nb);
        sup_text(&im, (int)ox, 10, 2, label, 0, 0, 0);
        sup_line(&im, PX(x_lo + 0.5), PY(s->gap_lo) + 2, PX(x_hi - 0.5), PY(s->gap_lo) + 2, 4, 110, 110, 110);
        sup_line(&im, PX(x_lo + 0.5), PY(s->gap_hi) - 2, PX(x_hi - 0.5), PY(s->gap_hi) - 2, 4, 110, 110, 110);
        for (i = 0; i < s->n; ++i) {
            unsigned char rgb[3];
            sup_colormap(s->c[i], rgb);
            sup_disc(&im, PX(s->x[i]), PY(s->z[i]), s->rc[i] * scale, rgb[0], rgb[1], rgb[2]);
        }
        for (i = 0; i < s->nb; ++i)
            sup_line(&im, PX(s->bx0[i]), PY(s->bz0[i]), PX(s->bx1[i]), PY(s->bz1[i]), 1.5, 255, 255, 255);
#undef PX
#undef PY
    }
    sup_colorbar(&im, w - (int)bar + 20, 60, w - (int)bar + 45, 60 + panel_h / 2, 0, 1, 6, "C");
    sup_text(&im, w - (int)bar + 4, 80 + panel_h / 2, 1, "axial slice\ny = axis\n\nwhite: broken\nbonds near\nthe slice\n\ngrey: platens",
             0, 0, 0);
    return c3_write_png(&im, dir, "crush3d_slices.png", "crush3d");
}

/* The core as a coaldiff geometry file (support/geometry.h's format, 3D):
   centres, radii and bonds, every number to 17 digits. 0, or 1 after a message. */
static int write_geometry(const c3_scene *sc, const char *path) {
    FILE *f = fopen(path, "w");
    int i, bad;
    if (!f) { fprintf(stderr, "crush3d: cannot write %s\n", path); return 1; }
    fprintf(f, "# crush3d's core: %d spheres (x y z radius, m) and %d bonds (one per Laguerre face)\n", sc->np, sc->nb);
    fprintf(f, "# platens at z = %.17g and z = %.17g; outline radius %.17g about (%.17g, %.17g)\n", sc->z_lo, sc->z_hi,
            sc->radius, sc->cx, sc->cy);
    fprintf(f, "# axis %.17g %.17g\n", sc->cx, sc->cy); /* read back by --geometry */
    fprintf(f, "coaldiff-geometry 1\ndimension 3\nparticles %d\n", sc->np);
    for (i = 0; i < sc->np; ++i) fprintf(f, "%.17g %.17g %.17g %.17g\n", sc->x[i], sc->y[i], sc->z[i], sc->rad[i]);
    fprintf(f, "bonds %d\n", sc->nb);
    for (i = 0; i < sc->nb; ++i) fprintf(f, "%d %d\n", sc->li[i], sc->lj[i]);
    bad = ferror(f) != 0;
    if (fclose(f) != 0) bad = 1;
    if (bad) fprintf(stderr, "crush3d: cannot write %s\n", path);
    return bad;
}

/* ---- main ------------------------------------------------------------------------- */

int main(int argc, char **argv) {
    run3d r;
    c3_scene sc;
    record3d rec;
    long steps = 0;
    double t0, dt_crit = 0, peak = 0, t_peak = 0;
    int st, failures, k, bad = 0, k_peak = 0, stopped = 0;
    crush_ckpt ck = crush_ckpt_default();
    static ckpt3d cs;
    sup_option opts[] = {
        C3_RUN_OPTIONS(r),
        {"--out", SUP_OPT_STRING, &r.out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
        {"--geometry", SUP_OPT_STRING, &r.p.geometry, NULL, 0,
         "the core from this file (coaldiff geometry or GenGeo LSMGeometry, 3D): its spheres, its bonds (none "
         "listed: one per Laguerre face); --n, --r-min, --r-max unused", SUP_RANGE_NONE, 0, 0},
        {"--write-geometry", SUP_OPT_STRING, &r.write_geometry, NULL, 0,
         "write the core (coaldiff geometry format, 3D: spheres and bonds) to this file and exit", SUP_RANGE_NONE, 0,
         0},
        {"--force", SUP_OPT_FLAG, &r.force, NULL, 0, "run even when the work is above 2e9 sphere steps or --n above 1e5",
         SUP_RANGE_NONE, 0, 0},
        CRUSH_CKPT_OPTIONS(ck),
    };
    memset(&r, 0, sizeof r);
    r.p = c3_default_params("crush3d", 10000);
    r.t_end = 10; r.dt_frac = 0.15; r.csv_every = 0.05; r.vtk_every = 1; r.out = "out"; r.write_geometry = ""; r.p.geometry = "";
    memset(&rec, 0, sizeof rec);

    st = sup_parse(argc, argv, "crush3d",
                   "A bonded cylindrical coal core (random dense packing, diameter : height 1 : 2) crushed between two "
                   "platens while gas desorbs from every opened face (Fig. 6 in 3D).",
                   opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? sup_check_stdout("crush3d") : 2;
    if ((st = check_run(&r)) != 0) return st;
    if ((st = c3_build(&sc, &r.p)) != 0) { c3_free(&sc); return st; }
    if (*r.write_geometry) {
        st = write_geometry(&sc, r.write_geometry);
        c3_free(&sc);
        return st;
    }
    if ((st = plan_run(&r, &sc)) != 0) { c3_free(&sc); return st; }
    if ((st = dem_prepare3d(&sc.s)) != DEM_OK) {
        fprintf(stderr, "crush3d: %s\n", dem_status_message(st));
        c3_free(&sc);
        return 1;
    }
    dem_critical_dt3d(&sc.s, &dt_crit);
    if (*r.p.geometry)
        printf("crush3d: %d spheres from %s (%s format, read in %.1f s), %d bonds (%s, %.2f per sphere; %d "
               "Laguerre faces without a bond, open from the start, %.6g m^3/s), axis (%.17g, %.17g) from %s, "
               "%s section %.4g x %.4g m (%s), height %.4g m; within 0.01 r_mean of the platens at t = 0: %d and %d "
               "spheres\n", sc.np, r.p.geometry, sc.file_format == SUP_GEOMETRY_GENGEO ? "GenGeo" : "coaldiff",
               sc.pack_seconds, sc.nb, sc.nfb ? "the file's" : "one per Laguerre face", 2.0 * sc.nb / sc.np,
               sc.n_open_faces, sc.k_open_faces, sc.cx, sc.cy, sc.axis_from_file ? "its '# axis' line" :
               "the middle of its extents", sc.box_core ? "rectangular" : "circular",
               sc.box_core ? sc.sect[1] - sc.sect[0] : 2 * sc.radius, sc.box_core ? sc.sect[3] - sc.sect[2] : 2 * sc.radius,
               sc.box_core ? "the box of its extents" : "radius of its outermost sphere", sc.h0, seated(&sc, 0),
               seated(&sc, 1));
    else
        printf("crush3d: %d spheres (of %d packed in %.1f s), %d bonds (one per Laguerre face, %.2f per sphere), "
               "radius %.4g m, height %.4g m (1 : %.3f); within 0.01 r_mean of the platens at t = 0: %d and %d "
               "spheres\n", sc.np, sc.n_packed, sc.pack_seconds, sc.nb, 2.0 * sc.nb / sc.np, sc.radius, sc.h0,
               sc.h0 / (2 * sc.radius), seated(&sc, 0), seated(&sc, 1));
    printf("crush3d: cells in %.1f s (outline %d planes); surface conductance %.6g m^3/s; wave speed %.4g m/s, "
           "platens %g m/s each (v/c %.2g, rho c v %.3g Pa); affine modulus %.4g Pa, density %.4g kg/m^3\n",
           sc.cells_seconds, sc.nplanes, sc.k_surface, r.wave, r.p.speed, r.p.speed / r.wave,
           r.rho * r.wave * r.p.speed, r.modulus, r.rho);
    printf("crush3d: dt %.5g (<= %g dt_crit %.5g), %ld steps; D_m %g, dt_max %.5g\n", r.dt, r.dt_frac, dt_crit,
           r.n_steps, r.p.dm, (double)sc.d.dt_max);
    if ((st = crush_ckpt_setup(&ck, "crush3d", r.out)) != 0) { c3_free(&sc); return st; }
    if (sup_mkdir_p(r.out) || record_open(&rec, &r, &sc, ck.restart != NULL)) {
        record_free(&rec); c3_free(&sc);
        return 1;
    }
    ckpt_parts(&cs, &r, &sc, &rec);
    if (ck.restart) {
        if (c3_ckpt_load(&ck, "crush3d", cs.opts, cs.part, cs.n, &rec.csv, rec.csv_path, &steps, &sc, cs.scal) ||
            ckpt_record(&cs, &rec, &sc, 0)) {
            if (rec.csv) fprintf(stderr, "crush3d: option --restart: %s: the record's counts are out of range\n",
                                 ck.restart);
            record_free(&rec); c3_free(&sc);
            return 1;
        }
    }
    t0 = sup_now();
    failures = run(&sc, &r, &rec, &steps, &ck, &cs, &stopped);
    if (fclose(rec.csv) != 0) { failures++; fprintf(stderr, "crush3d: cannot write %s\n", rec.csv_path); }
    rec.csv = NULL;
    if (stopped) { /* no figures for a run that stopped part way */
        record_free(&rec); c3_free(&sc);
        if (stopped < 0) {
            fprintf(stderr, "crush3d: stopped at t = %.6g, but the checkpoint %s could not be written: the outputs "
                    "end there and cannot be resumed\n", steps * r.dt, ck.path);
            sup_check_stdout("crush3d");
            return 1;
        }
        if (sup_check_stdout("crush3d")) return 1;
        st = crush_ckpt_stopped(&ck, "crush3d", steps * r.dt);
        return failures ? 1 : st;
    }
    for (k = 0; k < rec.rows; ++k)
        if (rec.stress[k] > peak) { peak = rec.stress[k]; t_peak = rec.t[k]; k_peak = k; }
    printf("crush3d: %ld steps in %.1f s (%.3g sphere-steps/s); %ld of %d bonds broken (%.1f%%), %ld rebuilds\n",
           steps, sup_now() - t0, steps * (double)sc.np / (sup_now() - t0), rec.broken_total, sc.nb,
           100.0 * rec.broken_total / sc.nb, sc.s.rebuilds);
    printf("crush3d: mechanics %.1f s (%.3g sphere-steps/s, %.0f ns per sphere-step; CPU %.1f s, %.0f ns per "
           "sphere-step), diffusion and openings %.1f s (CPU %.1f s; two systems), outputs the rest\n", r.t_mech,
           steps * (double)sc.np / r.t_mech, r.t_mech / (steps * (double)sc.np) * 1e9, r.cpu_mech,
           r.cpu_mech / (steps * (double)sc.np) * 1e9, r.t_diff, r.cpu_diff);
    printf("crush3d: peak stress %.4g Pa at t = %.3g s; released fraction at t = %g: crushed %.4f, reference %.4f\n",
           peak, t_peak, r.t_end, rec.rows ? rec.rel[rec.rows - 1] : 0, rec.rows ? rec.rel_ref[rec.rows - 1] : 0);
    {   /* secant moduli at half the peak stress, before the peak */
        double es = 0, eg = 0;
        for (k = 0; k < rec.rows && rec.t[k] <= t_peak; ++k)
            if (rec.stress[k] >= 0.5 * peak) {
                es = rec.strain[k] > 0 ? rec.stress[k] / rec.strain[k] : 0;
                eg = rec.gauge[k] > 0 ? rec.stress[k] / rec.gauge[k] : 0;
                break;
            }
        printf("crush3d: peak at platen strain %.4g, gauge strain %.4g; secant modulus at half the peak: platens "
               "%.4g Pa, gauge %.4g Pa (bands of %d and %d spheres)\n", rec.rows ? rec.strain[k_peak] : 0,
               rec.rows ? rec.gauge[k_peak] : 0, es, eg, rec.nband[0], rec.nband[1]);
    }
    printf("crush3d: worst |held + released - initial| / initial at the CSV rows: crushed %.2e, reference %.2e\n",
           rec.worst, rec.worst_ref);
    if (!(rec.worst <= 1e-12) || !(rec.worst_ref <= 1e-12)) {
        fprintf(stderr, "crush3d: the amount budget is off by more than 1e-12\n");
        bad = 1;
    }
    failures += write_plots(&rec, &r, &sc);
    failures += write_slices(&rec, &sc, r.out);
    {
        static const char *const stems[2] = {"crush3d_particles", "crush3d_bonds"}, *const exts[2] = {"vtu", "vtu"};
        failures += c3_write_pvd(r.out, "crush3d", rec.frame, rec.vtk_t, 2, stems, exts);
    }
    printf("crush3d: wrote %s/{crush3d_gas.csv, crush3d_stress_strain.svg, crush3d_desorption.svg, crush3d_slices.png, "
           "crush3d_{particles,bonds}_0000..%04d.vtu, crush3d.pvd}\n", r.out, rec.frame - 1);
    record_free(&rec);
    c3_free(&sc);
    failures += sup_check_stdout("crush3d");
    return failures || bad ? 1 : 0;
}
