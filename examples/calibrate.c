/* calibrate.c - what D_m a packing gives: the plane-sheet test along each axis of any
   packing of disks or spheres, with the paper's uniform conductance and with the
   Laguerre-cell conductances of coaldiff.h, and the cells' conductances and measures
   written for a host.

     ./build/calibrate --geometry FILE [--dm D_m] [--touch GAP] [--out DIR] [--force]

   FILE: the coaldiff geometry format (2D, or 3D with its "dimension 3" line) or a GenGeo
   .geo file (2D or 3D), read by examples/support/geometry.h. The sample is the box that
   bounds the particles; along each axis its two faces across that axis are held through
   the cells' boundary faces and the rest are sealed, so the thickness is the box's. For
   each axis and each rule (examples/cells_scene.h has the details):
     half_time    all at 1, both faces at 0: D_m = tau_1/2 l^2 / t_1/2 (Crank eq. 6,
                  tau_1/2 = 0.0491826849, the root of eq. 6 = 1/2; RKL2 steps);
     steady_flux  faces at 1 and 0: D_m = flux l / (dC section) (backward Euler to the
                  steady state).
   Rules: laguerre, g_ij = D_m A_ij / d_ij and the cell measures; uniform, the paper's
   D_p = D_m / sqrt(3) with the hexagonal cell (sqrt(3)/2) d^2 in 2D, the FCC
   D_p = D_m d / (2 sqrt 2) with d^3 / sqrt(2) in 3D (d the mean diameter), on the file's
   bonds if it lists any, else on every pair whose gap is below GAP (r_i + r_j). With the
   Laguerre conductances the steady flux gives D_m to round-off on any packing (the
   linear field is the discrete steady state: coaldiff.h's cells section derives it) and
   the half time converges to it at second order in d / l.

   OUTPUTS (in --out, default out/; indices are 0-based, in the order of FILE; D_m and
   lengths in the units of FILE and --dm):
     calibration_any.csv    axis,conductance,method,D_m_target,D_m_measured,rel_error
     cells_particles.csv    particle,x,y,z,radius,measure,k_surface
                            measure: the cell's area (2D) or volume (3D), the m_i of
                            cd_particles.measure; k_surface: sum of D_m A_b / h_b over its
                            boundary faces, its conductance to an outside concentration
                            through every face of the box (cd_exposure.k_surface)
     cells_links.csv        i,j,face,distance,h_i,h_j,conductance,open_i,open_j
                            every pair with a face of non-zero measure: face length (2D)
                            or area (3D) A, centre distance d, the face's distances from
                            the two centres, conductance = D_m A / d (cd_links.g), and the
                            conductances a crack through the face gives each side,
                            D_m A / h_i and D_m A / h_j (cd_exposure.open_i, open_j)
     cells_boundary.csv     particle,plane,face,h,conductance
                            every face on the box: plane 0..5 = x lo, x hi, y lo, y hi,
                            z lo, z hi; conductance = D_m A_b / h_b to the plane's value
   WORK. Before anything runs, the work of every axis and rule is estimated from the
   networks' stability limits (cs_sheet_work: the half time's RKL2 stages, the steady
   state's CG bound), in particle-passes (support/work.h); above 3e10 (some minutes) the
   run is refused with one sentence unless --force is given. Exit codes: 0, 1 (a file
   that cannot be read or written, cells that cannot be built), 2 (an option refused).

   `make calibrate` runs it on examples/data/dem2d_r4_t40.cdg (1530 disks, radius ratio
   1:4, 40 mean diameters: dem_random_pack). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coaldiff.h"
#include "support/cli.h"
#include "support/fs.h"
#include "support/geometry.h"
#include "support/progress.h"
#include "cells_scene.h"

static const char *prog = "calibrate";

/* Particle-passes (support/work.h) a run may start without --force: some minutes. */
#define CALIBRATE_WORK_LIMIT 3e10

/* The work of every axis and rule (cs_sheet_work) against the limit: 0 to run, 2 after
   one sentence on stderr when it is above the limit without --force, 1 when a network
   cannot be set up. */
static int calibrate_plan(const char *file, const cs_packing *p, const cs_cells *c, double dm, int nc, const int *ci,
                          const int *cj, int force) {
    double work = 0, w;
    int axis, rule, st;
    char what[1200];
    for (axis = 0; axis < p->dim; ++axis)
        for (rule = 0; rule < 2; ++rule) {
            if ((st = cs_sheet_work(p, c, axis, rule, dm, nc, ci, cj, CD_RKL2, 0, &w)) != CD_OK) {
                fprintf(stderr, "%s: --geometry %s: the %s network along %c: %s\n", prog, file,
                        rule == CS_LAGUERRE ? "laguerre" : "uniform", "xyz"[axis], cd_status_message(st));
                return 1;
            }
            work += w;
        }
    snprintf(what, sizeof what, "--geometry %s (%d particles, radii %g .. %g)", file, p->n, p->r_min, p->r_max);
    printf("%s: work estimate %.3g particle-passes (limit %.3g without --force)\n", prog, work, CALIBRATE_WORK_LIMIT);
    return sup_work_refused(prog, what, work, CALIBRATE_WORK_LIMIT, force) ? 2 : 0;
}

/* The sheet test along one axis with both rules: four table lines and CSV rows. */
static int calibrate_axis(const cs_packing *p, const cs_cells *c, int axis, double dm, int nc, const int *ci,
                          const int *cj, FILE *csv) {
    static const char *const rules[2] = {"laguerre", "uniform"};
    int rule, st;
    for (rule = 0; rule < 2; ++rule) {
        cs_sheet r;
        double v[2];
        int m;
        if ((st = cs_sheet_run(p, c, axis, rule, dm, nc, ci, cj, CD_RKL2, 0, &r)) != CD_OK) {
            fprintf(stderr, "%s: axis %c, %s: %s\n", prog, "xyz"[axis], rules[rule], cd_status_message(st));
            return 1;
        }
        v[0] = r.D_half; v[1] = r.D_flux;
        for (m = 0; m < 2; ++m) {
            const char *method = m ? "steady_flux" : "half_time";
            printf("%-4c  %-11s  %-11s  %-10.6g  %-17.15g %+.3e   %.2f s\n", "xyz"[axis], rules[rule], method, dm,
                   v[m], v[m] / dm - 1, m ? r.seconds_flux : r.seconds_half);
            fprintf(csv, "%c,%s,%s,%.17g,%.17g,%.6e\n", "xyz"[axis], rules[rule], method, dm, v[m], v[m] / dm - 1);
        }
    }
    return 0;
}

/* The three files of the cells (see the top of this file). */
static int write_cells(const char *out, const cs_packing *p, const cs_cells *c, double dm) {
    char path[3][1024];
    FILE *f[3];
    cd_real *g = (cd_real *)cs_alloc((size_t)c->np, sizeof(cd_real)), *ks = (cd_real *)cs_alloc((size_t)p->n, sizeof(cd_real));
    int i, k, bad = 0;
    f[0] = sup_open_out(out, "cells_particles.csv", path[0], sizeof path[0]);
    f[1] = sup_open_out(out, "cells_links.csv", path[1], sizeof path[1]);
    f[2] = sup_open_out(out, "cells_boundary.csv", path[2], sizeof path[2]);
    if (!g || !ks || !f[0] || !f[1] || !f[2] || cd_cells_links(&c->s, &c->o, dm, g) != CD_OK) bad = 1;
    for (k = 0; !bad && k < c->o.n_bfaces; ++k)
        if (c->o.bf_face[k] > 0) ks[c->o.bf_particle[k]] += (cd_real)(dm * c->o.bf_face[k] / c->o.bf_h[k]);
    if (!bad) {
        fprintf(f[0], "particle,x,y,z,radius,measure,k_surface\n");
        for (i = 0; i < p->n; ++i)
            fprintf(f[0], "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", i, p->x[i], p->y[i], p->z[i], p->r[i],
                    (double)c->o.measure[i], (double)ks[i]);
        fprintf(f[1], "i,j,face,distance,h_i,h_j,conductance,open_i,open_j\n");
        for (k = 0; k < c->np; ++k) {
            double ki = 0, kj = 0, h = (double)c->o.h_i[k], A = (double)c->o.face[k], d;
            int a = c->pi[k], b = c->pj[k];
            if (!(A > 0)) continue;
            d = sqrt((p->x[b] - p->x[a]) * (p->x[b] - p->x[a]) + (p->y[b] - p->y[a]) * (p->y[b] - p->y[a]) +
                     (p->z[b] - p->z[a]) * (p->z[b] - p->z[a]));
            if (cd_cells_opening(&c->s, &c->o, k, dm, &ki, &kj) != CD_OK) ki = kj = NAN; /* a face behind a centre */
            fprintf(f[1], "%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", a, b, A, d, h, d - h, (double)g[k], ki, kj);
        }
        fprintf(f[2], "particle,plane,face,h,conductance\n");
        for (k = 0; k < c->o.n_bfaces; ++k)
            fprintf(f[2], "%d,%d,%.17g,%.17g,%.17g\n", c->o.bf_particle[k], c->o.bf_plane[k], (double)c->o.bf_face[k],
                    (double)c->o.bf_h[k], c->o.bf_face[k] > 0 ? dm * c->o.bf_face[k] / c->o.bf_h[k] : 0.0);
    }
    for (k = 0; k < 3; ++k)
        if (f[k] && sup_close_out(f[k], path[k]) != 0) bad = 1;
    free(g); free(ks);
    return bad;
}

/* What was read and what the cells and contacts are. */
static void describe(const char *file, const cs_packing *p, const cs_cells *c, int nc, double touch) {
    int k;
    printf("%s: %s: %dD, %d particles, radii %g .. %g (mean diameter %g), box", prog, file, p->dim, p->n, p->r_min,
           p->r_max, 2 * p->r_mean);
    for (k = 0; k < p->dim; ++k) printf("%s%g", k ? " x " : " ", p->hi[k] - p->lo[k]);
    printf(" (");
    for (k = 0; k < p->dim; ++k) printf("%s%.1f", k ? " x " : "", (p->hi[k] - p->lo[k]) / (2 * p->r_mean));
    printf(" mean diameters)\n%s: cells in %.2f s (%d candidate pairs, rc %.3g), %d empty; %d contacts for the uniform "
           "rule (coordination %.2f; ", prog, c->seconds, c->np, c->s.rc, c->o.stats.n_empty, nc, 2.0 * nc / p->n);
    if (p->nb) printf("the file's bonds)\n");
    else printf("gap below %g (r_i + r_j))\n", touch);
}

int main(int argc, char **argv) {
    const char *file = "examples/data/dem2d_r4_t40.cdg", *out = "out";
    double dm = 1, touch = 1e-3, t0 = sup_now();
    char msg[1400], path[1024];
    int *ci = NULL, *cj = NULL, nc = 0, axis, st, bad = 0, force = 0;
    cs_packing p;
    cs_cells c;
    FILE *csv;
    sup_option opts[] = {
        {"--geometry", SUP_OPT_STRING, &file, NULL, 0, "the packing: coaldiff geometry (2D or 3D) or GenGeo .geo "
         "(2D or 3D)", SUP_RANGE_NONE, 0, 0},
        {"--dm", SUP_OPT_DOUBLE, &dm, NULL, 0, "D_m, the target macroscopic diffusivity (length^2/time, the "
         "file's length unit)", SUP_MIN_OPEN | SUP_MAX, 0, 1e100},
        {"--touch", SUP_OPT_DOUBLE, &touch, NULL, 0, "uniform rule without bonds in the file: a contact where the gap "
         "is below this times r_i + r_j (dimensionless)", SUP_MIN | SUP_MAX, 0, 1},
        {"--out", SUP_OPT_STRING, &out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
        {"--force", SUP_OPT_FLAG, &force, NULL, 0, "run even when the work estimate is above 3e10 particle-passes "
         "(some minutes)", SUP_RANGE_NONE, 0, 0},
    };
    st = sup_parse(argc, argv, prog, "D_m of a packing along each axis by the sheet test (half time, steady flux), "
                   "with the uniform and the Laguerre conductances; writes the cells' conductances and measures.",
                   opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? 0 : 2;
    if (cs_packing_load(file, &p, msg, sizeof msg) != 0) {
        fprintf(stderr, "%s: %s\n", prog, msg);
        return 1;
    }
    if ((st = cs_cells_build(&p, NULL, NULL, 0, NULL, &c)) != CD_OK) {
        fprintf(stderr, "%s: the cells: %s (where %ld)\n", prog, cd_status_message(st), c.where);
        cs_cells_free(&c); cs_packing_free(&p);
        return 1;
    }
    if (cs_contacts(&p, &c, touch, &ci, &cj, &nc) != 0) {
        fprintf(stderr, "%s: out of memory for the contacts of %d particles\n", prog, p.n);
        free(ci); free(cj); cs_cells_free(&c); cs_packing_free(&p);
        return 1;
    }
    describe(file, &p, &c, nc, touch);
    if ((st = calibrate_plan(file, &p, &c, dm, nc, ci, cj, force)) != 0) {
        free(ci); free(cj); cs_cells_free(&c); cs_packing_free(&p);
        return st;
    }
    if (!(csv = sup_open_out(out, "calibration_any.csv", path, sizeof path))) {
        free(ci); free(cj); cs_cells_free(&c); cs_packing_free(&p);
        return 1;
    }
    fprintf(csv, "axis,conductance,method,D_m_target,D_m_measured,rel_error\n");
    printf("axis  conductance  method       D_m target  D_m measured      rel. error   time\n");
    for (axis = 0; axis < p.dim && !bad; ++axis) bad = calibrate_axis(&p, &c, axis, dm, nc, ci, cj, csv);
    if (sup_close_out(csv, path) != 0) bad = 1;
    if (!bad) bad = write_cells(out, &p, &c, dm);
    if (!bad)
        printf("%s: %.2f s in all; wrote %s/calibration_any.csv, cells_particles.csv, cells_links.csv, "
               "cells_boundary.csv\n", prog, sup_now() - t0, out);
    if (sup_check_stdout(prog) != 0) bad = 1;
    free(ci); free(cj);
    cs_cells_free(&c);
    cs_packing_free(&p);
    return bad ? 1 : 0;
}
