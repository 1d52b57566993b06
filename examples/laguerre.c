/* laguerre.c - the Laguerre-cell conductances of coaldiff.h verified on packings that are
   not lattices (issue 12), every number against Crank's analytic solutions.

   Part "sheet": the plane-sheet test of examples/cells_scene.h (half time, Crank eq. 6,
   and the steady flux) along every axis of random packings, with the Laguerre
   conductances and with the paper's uniform rule, and the size study:
     dem2d_rR_tT   dem_random_pack (dem.h), radius ratio 1:R (radii in [1/R, 1]), about
                   T mean diameters thick (examples/data, made by --write-samples);
     gengeo*       GenGeo's InsertGenerator2D / 3D (examples/data/make_gengeo.py);
     pack3d_rR_tT  dem_random_pack3d (dem.h), made here (seeded; T = 40 with --big 1,
                   about 3 minutes each).
   Part "lattice": the same test on hex and square (40 layers per axis) and FCC, BCC and
   simple cubic (16 layers) lattices of radius-1 particles. Laguerre: the steady flux
   against the target D_m; the half time against Crank's eq. 6 and, on square and simple
   cubic, where the lattice along an axis is the N-cell sheet with half-cells at its
   faces, against that sheet's own sine series (ghost_sheet_D): what is left is the time
   error of the 200 RKL2 steps. Uniform rule: the steady flux against its closed form on
   square and simple cubic (uniform_flux_ref), against the interior lattice's value on
   the others.
   Part "cylinder" (paper Figures 4-5): a disc cut from the hexagonal packing of radius-1
   disks (every centre within R of the centre disk, dem_disc_build), its cells clipped by
   the circle of radius a: a regular polygon of N half-planes (facets 0.25 long) whose area
   is pi a^2. a = a_cells = sqrt(N 2 sqrt(3) / pi), the disc of the particles' hexagonal
   cells (section 5 of docs/VALIDATION.md), so that the rim cells are about the size of the
   others; and, to show how much the choice matters, a = R + 1, the rim particles' outer
   edge. The boundary faces exchange with the surface concentration 0 (cd_cells_boundary),
   the rest starts at 1. M_t/M_inf = released / (pi a^2) against Crank's eq. 12 at
   tau = D_m t / a^2, D_m = 1, up to tau = 1; and D_m from the half time,
   tau_1/2 a^2 / t_1/2 (cd_cylinder_half_tau).
   Part "sphere": the same for a ball cut from FCC (nearest neighbours 2, the spheres
   whose centre is within R of a lattice site; a = a_cells, the ball of N rhombic
   dodecahedra 4 sqrt(2)) and from the random packing pack3d_r2_t20 (the spheres whose
   centre is within R of the box centre; a = the ball of their Laguerre cells in the
   packing), clipped by a polyhedron of tangent planes at a Fibonacci set of points (facets
   of unit area; its volume is within 2e-4 / a^2 of the ball's: the comparison uses the
   radius of its volume), against cd_sphere_loss (Crank 6.20) and cd_sphere_half_tau.
   Integrator of the curves: Crank-Nicolson (cd_step) on a time grid that starts at
   dt_max / 100 and grows as dt = eps t (eps = 0.01; 0.005 with --check-integrator to
   show the time error): second order, and every mode is resolved (lambda dt < 1) until
   lambda t > 1/eps, by when it has decayed, so CN's undamped response to unresolved
   modes never shows.

   Outputs (in --out): laguerre_sheet.csv, laguerre_lattice.csv, laguerre_cylinder.csv,
   laguerre_sphere.csv; every file and stdout checked (a failed write: exit 1).
   Deterministic: the same numbers on every run.
   WORK. The study is fixed: no option sets a size, so none can start an endless run
   (--big and --check-integrator are 0 or 1, --part a list of the four parts); its cost
   is what the Makefile's laguerre target states. The shipped samples are checked before
   anything runs. Exit codes: 0, 1 (a file that cannot be read or written, a run that
   failed), 2 (an option refused). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coaldiff.h"
#include "../dem.h"
#include "support/cli.h"
#include "support/fs.h"
#include "support/geometry.h"
#include "support/progress.h"
#include "cells_scene.h"

#define PI 3.14159265358979323846

static const char *prog = "laguerre";

/* ---- the packings ------------------------------------------------------------------ */

/* A packing of the sheet study: a file of the data directory, or made here. */
typedef struct sample_def {
    const char *name;
    int dim, ratio, thick; /* made here when file is NULL */
    const char *file;
    int big;               /* only with --big 1 */
} sample_def;

static const sample_def samples[] = {
    {"dem2d_r2_t10", 2, 2, 10, "dem2d_r2_t10.cdg", 0}, {"dem2d_r2_t20", 2, 2, 20, "dem2d_r2_t20.cdg", 0},
    {"dem2d_r2_t40", 2, 2, 40, "dem2d_r2_t40.cdg", 0}, {"dem2d_r4_t10", 2, 4, 10, "dem2d_r4_t10.cdg", 0},
    {"dem2d_r4_t20", 2, 4, 20, "dem2d_r4_t20.cdg", 0}, {"dem2d_r4_t40", 2, 4, 40, "dem2d_r4_t40.cdg", 0},
    {"gengeo2d_r2", 2, 2, 40, "gengeo2d_r2.geo", 0},   {"gengeo2d_r4", 2, 4, 40, "gengeo2d_r4.geo", 0},
    {"gengeo3d_r2", 3, 2, 16, "gengeo3d_r2.geo", 0},   {"gengeo3d_r4", 3, 4, 16, "gengeo3d_r4.geo", 0},
    {"pack3d_r2_t10", 3, 2, 10, NULL, 0},              {"pack3d_r2_t20", 3, 2, 20, NULL, 0},
    {"pack3d_r2_t40", 3, 2, 40, NULL, 1},              {"pack3d_r4_t10", 3, 4, 10, NULL, 0},
    {"pack3d_r4_t20", 3, 4, 20, NULL, 0},              {"pack3d_r4_t40", 3, 4, 40, NULL, 1},
};
#define NSAMPLES ((int)(sizeof samples / sizeof samples[0]))

/* Radii uniform in [1/ratio, 1]; n for a box about thick mean diameters wide at the packing
   fraction the packer reaches (0.84 in 2D, 0.63 in 3D). */
static int packing_count(int dim, int ratio, int thick) {
    double rmin = 1.0 / ratio, L = thick * (1 + rmin), er2 = (1 - rmin * rmin * rmin) / (3 * (1 - rmin));
    double er3 = (1 - pow(rmin, 4)) / (4 * (1 - rmin));
    if (ratio == 1) er2 = er3 = 1;
    return dim == 2 ? (int)(0.84 * L * L / (PI * er2) + 0.5) : (int)(0.63 * L * L * L / (4.0 / 3 * PI * er3) + 0.5);
}

/* A packing from dem_random_pack (2D) or dem_random_pack3d (3D), seed 1000 ratio + thick. */
static int packing_make(int dim, int ratio, int thick, cs_packing *p) {
    dem_pack_spec sp = dem_default_pack_spec();
    double box[6];
    size_t wb;
    void *w;
    int st;
    sp.n = packing_count(dim, ratio, thick);
    sp.r_min = 1.0 / ratio; sp.r_max = 1; sp.seed = (unsigned long long)(1000 * ratio + thick);
    wb = dim == 2 ? dem_pack_work_bytes(sp.n) : dem_pack3d_work_bytes(sp.n);
    w = malloc(wb);
    if (!w || cs_packing_alloc(p, dim, sp.n, 0) != 0) { free(w); return DEM_ERR_WORK_SIZE; }
    st = dim == 2 ? dem_random_pack(&sp, p->x, p->y, p->r, w, wb, box)
                  : dem_random_pack3d(&sp, p->x, p->y, p->z, p->r, w, wb, box);
    free(w);
    if (st == DEM_OK) cs_packing_box(p);
    else cs_packing_free(p);
    return st;
}

/* A packing made here (3D), read from keep/NAME.cdg when that file exists, else made and,
   with keep set, written there: the packer is deterministic, so the file only saves time. */
static int packing_get(const char *keep, int dim, int ratio, int thick, cs_packing *p) {
    char name[64], path[1024], msg[1400];
    FILE *f;
    int st;
    double t0 = sup_now();
    snprintf(name, sizeof name, "pack%dd_r%d_t%d.cdg", dim, ratio, thick);
    snprintf(path, sizeof path, "%s/%s", keep, name);
    if (*keep && (f = fopen(path, "rb")) != NULL) {
        fclose(f);
        if (cs_packing_load(path, p, msg, sizeof msg) == 0) {
            fprintf(stderr, "%s: read %s\n", prog, path);
            return DEM_OK;
        }
        fprintf(stderr, "%s: %s\n", prog, msg);
    }
    fprintf(stderr, "%s: packing %s (%d particles) ...\n", prog, name, packing_count(dim, ratio, thick));
    if ((st = packing_make(dim, ratio, thick, p)) != DEM_OK) return st;
    fprintf(stderr, "%s: packed in %.1f s\n", prog, sup_now() - t0);
    if (*keep && (f = sup_open_out(keep, name, path, sizeof path)) != NULL) {
        fprintf(f, "# dem_random_pack3d (dem.h): %d spheres, radii uniform in [%g, 1], seed %d (examples/laguerre.c)\n",
                p->n, 1.0 / ratio, 1000 * ratio + thick);
        st = dim == 3 ? sup_geometry_write3_fp(f, p->n, p->x, p->y, p->z, p->r, NULL, 0, NULL, NULL, NULL)
                      : sup_geometry_write_fp(f, p->n, p->x, p->y, p->r, NULL, 0, NULL, NULL, NULL);
        if (sup_close_out(f, path) != 0 || st != 0) return DEM_ERR_INVALID_ARGUMENT;
    }
    return DEM_OK;
}


/* --write-samples: the dem_random_pack samples of the data directory. */
static int write_samples(const char *dir) {
    int k;
    for (k = 0; k < NSAMPLES; ++k) {
        const sample_def *d = samples + k;
        cs_packing p;
        char path[1024];
        FILE *f;
        int st;
        if (!d->file || strncmp(d->name, "dem2d", 5) != 0) continue;
        fprintf(stderr, "%s: making %s (%d disks)\n", prog, d->name, packing_count(2, d->ratio, d->thick));
        if ((st = packing_make(2, d->ratio, d->thick, &p)) != DEM_OK) {
            fprintf(stderr, "%s: %s\n", prog, dem_status_message(st));
            return 1;
        }
        if (!(f = sup_open_out(dir, d->file, path, sizeof path))) { cs_packing_free(&p); return 1; }
        fprintf(f, "# dem_random_pack (dem.h): %d disks, radii uniform in [%g, 1], seed %d, box %.17g x %.17g\n"
                   "# (examples/laguerre.c --write-samples)\n",
                p.n, 1.0 / d->ratio, 1000 * d->ratio + d->thick, p.hi[0] - p.lo[0], p.hi[1] - p.lo[1]);
        st = sup_geometry_write_fp(f, p.n, p.x, p.y, p.r, NULL, 0, NULL, NULL, NULL);
        cs_packing_free(&p);
        if (sup_close_out(f, path) != 0 || st != 0) return 1;
        printf("%s: wrote %s\n", prog, path);
    }
    return 0;
}

/* ---- part 1: the sheet --------------------------------------------------------------- */

static const char *axis_name = "xyz";

/* One packing: cells, contacts, and per axis and rule the half time and the steady flux;
   a line each on stdout and two CSV rows. */
static int sheet_sample(const sample_def *d, const cs_packing *p, FILE *csv, int check) {
    cs_cells c;
    int *ci = NULL, *cj = NULL, nc = 0, ax, rule, st, bad = 0;
    double thick = (p->hi[0] - p->lo[0]) / (2 * p->r_mean);
    if ((st = cs_cells_build(p, NULL, NULL, 0, NULL, &c)) != CD_OK) {
        fprintf(stderr, "%s: %s: cells: %s (particle %ld)\n", prog, d->name, cd_status_message(st), c.where);
        cs_cells_free(&c);
        return 1;
    }
    if (cs_contacts(p, &c, 1e-3, &ci, &cj, &nc) != 0) { cs_cells_free(&c); return 1; }
    printf("%-14s %dD 1:%d  n = %6d  %5.1f d thick  cells %.2f s  contacts %d (z = %.2f%s)\n", d->name, p->dim,
           d->ratio, p->n, thick, c.seconds, nc, 2.0 * nc / p->n, p->nb ? ", the file's bonds" : "");
    for (ax = 0; ax < p->dim; ++ax)
        for (rule = 0; rule < 2; ++rule) {
            cs_sheet r;
            const char *cname = rule == CS_LAGUERRE ? "laguerre" : "uniform";
            if ((st = cs_sheet_run(p, &c, ax, rule, 1.0, nc, ci, cj, CD_RKL2, 0, &r)) != CD_OK) {
                fprintf(stderr, "%s: %s %c %s: %s\n", prog, d->name, axis_name[ax], cname, cd_status_message(st));
                bad = 1;
                continue;
            }
            printf("  %c %-8s half time D_m %.6f (%+.3f%%)  steady flux D_m %.15f (%+.2e)  max|M-eq.6| %.4f"
                   "  %d links  %.2f + %.2f s\n", axis_name[ax], cname, r.D_half, 100 * (r.D_half - 1), r.D_flux,
                   r.D_flux - 1, r.max_dev, r.n_links, r.seconds_half, r.seconds_flux);
            fprintf(csv, "%s,%d,%d,%d,%.4f,%c,%s,half_time,1,%.10g,%.6e,%.6e\n", d->name, p->dim, d->ratio, p->n,
                    thick, axis_name[ax], cname, r.D_half, r.D_half - 1, r.max_dev);
            fprintf(csv, "%s,%d,%d,%d,%.4f,%c,%s,steady_flux,1,%.17g,%.6e,\n", d->name, p->dim, d->ratio, p->n,
                    thick, axis_name[ax], cname, r.D_flux, r.D_flux - 1);
            if (check && ax == 0 && rule == CS_LAGUERRE) { /* the time error of the 200 RKL2 steps */
                cs_sheet e, f;
                if (cs_sheet_run(p, &c, ax, rule, 1.0, nc, ci, cj, CD_RKL2, 2000, &e) == CD_OK &&
                    cs_sheet_run(p, &c, ax, rule, 1.0, nc, ci, cj, CD_EULER, 20000, &f) == CD_OK)
                    printf("  x laguerre half time: RKL2 in 200 steps %.8f, in 2000 steps %.8f (%+.1e); Euler in"
                           " 20000 steps %.8f (%+.1e; %ld steps)\n", r.D_half, e.D_half, r.D_half / e.D_half - 1,
                           f.D_half, f.D_half / e.D_half - 1, f.rate_evals);
            }
        }
    free(ci); free(cj);
    cs_cells_free(&c);
    return bad;
}

/* Every shipped sample of the sheet study opens (checked before anything runs): 1, or 0
   after one sentence on stderr naming --data and the file. */
static int samples_present(const char *data) {
    char file[1024];
    int k;
    for (k = 0; k < NSAMPLES; ++k) {
        FILE *f;
        if (!samples[k].file) continue;
        snprintf(file, sizeof file, "%s/%s", data, samples[k].file);
        if (!(f = fopen(file, "rb"))) {
            fprintf(stderr, "%s: --data %s: cannot open %s: %s\n", prog, data, samples[k].file, strerror(errno));
            return 0;
        }
        fclose(f);
    }
    return 1;
}

static int part_sheet(const char *data, const char *keep, const char *out, int big, int check) {
    char path[1024], msg[1400];
    FILE *csv = sup_open_out(out, "laguerre_sheet.csv", path, sizeof path);
    int k, bad = 0;
    if (!csv) return 1;
    fprintf(csv, "packing,dim,ratio,n,thickness_d,axis,conductance,method,D_m_target,D_m_measured,rel_error,"
                 "max_dev_eq6\n");
    for (k = 0; k < NSAMPLES; ++k) {
        const sample_def *d = samples + k;
        cs_packing p;
        if (d->big && !big) continue;
        if (d->file) {
            char file[1024];
            snprintf(file, sizeof file, "%s/%s", data, d->file);
            if (cs_packing_load(file, &p, msg, sizeof msg) != 0) { fprintf(stderr, "%s: %s\n", prog, msg); bad = 1; continue; }
        } else {
            int st = packing_get(keep, 3, d->ratio, d->thick, &p);
            if (st != DEM_OK) {
                fprintf(stderr, "%s: %s: %s\n", prog, d->name, dem_status_message(st));
                bad = 1;
                continue;
            }
        }
        bad |= sheet_sample(d, &p, csv, check && k == 1);
        cs_packing_free(&p);
        fflush(stdout);
    }
    if (sup_close_out(csv, path) != 0) bad = 1;
    return bad;
}

/* ---- part "lattice": the regular packings, where every number has a closed form ---------- */

/* A lattice of radius-1 particles (nearest neighbours 2), L layers along every axis, in
   integer site coordinates (i, j, k) times the layer spacing u:
     square  all (i, j), u = 2;           hex  x = 2 i + (j odd), y = sqrt(3) j;
     sc      all (i, j, k), u = 2;        fcc  i + j + k even, u = sqrt(2) (cube side 2 sqrt 2);
     bcc     i, j, k all even or all odd, u = 2 / sqrt(3) (cube side 4 / sqrt(3)). */
static int lattice_make(const char *kind, int L, cs_packing *p) {
    int dim = !strcmp(kind, "square") || !strcmp(kind, "hex") ? 2 : 3, pass, i, j, k, n = 0;
    double u = !strcmp(kind, "fcc") ? CS_SQRT2 : !strcmp(kind, "bcc") ? 2 / CS_SQRT3 : 2;
    for (pass = 0; pass < 2; ++pass) {
        if (pass == 1 && cs_packing_alloc(p, dim, n, 0) != 0) return -1;
        n = 0;
        for (i = 0; i < L; ++i)
            for (j = 0; j < L; ++j)
                for (k = 0; k < (dim == 3 ? L : 1); ++k) {
                    if (!strcmp(kind, "fcc") && (i + j + k) % 2) continue;
                    if (!strcmp(kind, "bcc") && !((i % 2 == 0 && j % 2 == 0 && k % 2 == 0) || (i % 2 && j % 2 && k % 2)))
                        continue;
                    if (pass == 1) {
                        p->x[n] = !strcmp(kind, "hex") ? 2 * i + (j % 2) : u * i;
                        p->y[n] = !strcmp(kind, "hex") ? CS_SQRT3 * j : u * j;
                        p->z[n] = dim == 3 ? u * k : 0;
                        p->r[n] = 1;
                    }
                    ++n;
                }
    }
    cs_packing_box(p);
    return 0;
}

/* The plane sheet of N cells of thickness h (Dirichlet 0 on both faces through half-cells,
   the cell-centred finite volumes of a square or simple cubic lattice along an axis):
   C_t = (D/h^2) (C_{i-1} - 2 C_i + C_{i+1}) with the ghosts C_0 = -C_1, C_{N+1} = -C_N.
   Its modes are sin(k pi (i - 1/2) / N), rates (4 D / h^2) sin^2(k pi / (2 N)), so from
   C = 1: M_t/M_inf = 1 - sum_k a_k S_k exp(-lambda_k t) / N with S_k = sum_i v_k(i) and
   a_k = S_k / sum_i v_k(i)^2. Returns D_m = tau_1/2 (N h)^2 / t_1/2 of that solution
   (bisection on t), what the lattice's half time gives without any time error. */
static double ghost_sheet_D(int N, double h, double D) {
    double lo = 0, hi = 1, tau = cd_sheet_half_tau(), l = N * h;
    int it, k, i;
    for (it = 0; it < 200; ++it) {
        double t = 0.5 * (lo + hi) * l * l / D, M = 1;
        for (k = 1; k <= N; ++k) {
            double S = 0, S2 = 0, lam = 4 * D / (h * h) * pow(sin(k * PI / (2.0 * N)), 2);
            for (i = 1; i <= N; ++i) {
                double v = sin(k * PI * (i - 0.5) / N);
                S += v; S2 += v * v;
            }
            M -= S * S / S2 / N * exp(-lam * t);
        }
        if (M < 0.5) lo = 0.5 * (lo + hi); else hi = 0.5 * (lo + hi);
    }
    return tau * l * l / (0.5 * (lo + hi) * l * l / D);
}

/* The uniform rule's steady flux on a lattice (N layers along the axis). square and sc,
   closed forms: every column is a chain of N - 1 links D_p between two boundary faces
   D_m A_b / h_b (A_b = d, d^2; h_b = d/2), so D_flux = N D_m / (1 + (N - 1) sqrt 3) and
   N D_m / (1 + 2 sqrt 2 (N - 1)). hex, fcc and bcc: the interior lattice's value, D_m for
   the rule's own lattices (hex, fcc: D_p is the Laguerre conductance of every contact) and
   sqrt(3) D_m / (2 sqrt 2) for bcc (4 links D_m d / (2 sqrt 2) to the next layer at a/2, one
   sphere per a^2); the sample's differs from it because the lateral walls cut the edge
   cells, whose boundary faces then no longer balance their contacts (a linear field is
   not the uniform network's steady state there). *exact says which. */
static double uniform_flux_ref(const char *kind, int N, int *exact) {
    *exact = 1;
    if (!strcmp(kind, "square")) return N / (1 + (N - 1) * CS_SQRT3);
    if (!strcmp(kind, "sc")) return N / (1 + 2 * CS_SQRT2 * (N - 1));
    *exact = 0;
    return !strcmp(kind, "bcc") ? CS_SQRT3 / (2 * CS_SQRT2) : 1;
}

/* Every lattice along every axis, both rules, each number beside its reference. */
static int part_lattice(const char *out) {
    static const char *const kinds[5] = {"hex", "square", "fcc", "bcc", "sc"};
    static const int layers[5] = {40, 40, 16, 16, 16};
    char path[1024];
    FILE *csv = sup_open_out(out, "laguerre_lattice.csv", path, sizeof path);
    int k, ax, rule, bad = 0;
    if (!csv) return 1;
    fprintf(csv, "lattice,dim,n,layers,axis,conductance,method,D_m_measured,reference,reference_value,rel_diff\n");
    printf("lattice: radius-1 particles, L layers along every axis; D_m target 1\n");
    for (k = 0; k < 5; ++k) {
        cs_packing p;
        cs_cells c;
        int *ci = NULL, *cj = NULL, nc = 0, st;
        if (lattice_make(kinds[k], layers[k], &p) != 0) { fclose(csv); return 1; }
        if ((st = cs_cells_build(&p, NULL, NULL, 0, NULL, &c)) != CD_OK || cs_contacts(&p, &c, 1e-3, &ci, &cj, &nc) != 0) {
            fprintf(stderr, "%s: %s: cells: %s\n", prog, kinds[k], cd_status_message(st));
            bad = 1;
        }
        printf("%-7s %dD n = %5d  L = %d  contacts %d\n", kinds[k], p.dim, p.n, layers[k], nc);
        for (ax = 0; !bad && ax < p.dim; ++ax)
            for (rule = 0; rule < 2; ++rule) {
                cs_sheet r;
                const char *cname = rule == CS_LAGUERRE ? "laguerre" : "uniform";
                double ref_flux = 1, gh = NAN;
                int exact = 1;
                if ((st = cs_sheet_run(&p, &c, ax, rule, 1.0, nc, ci, cj, CD_RKL2, 0, &r)) != CD_OK) {
                    fprintf(stderr, "%s: %s %c %s: %s\n", prog, kinds[k], axis_name[ax], cname, cd_status_message(st));
                    bad = 1;
                    continue;
                }
                if (rule == CS_UNIFORM) ref_flux = uniform_flux_ref(kinds[k], layers[k], &exact);
                fprintf(csv, "%s,%d,%d,%d,%c,%s,steady_flux,%.17g,%s,%.17g,%.6e\n", kinds[k], p.dim, p.n, layers[k],
                        axis_name[ax], cname, r.D_flux, rule == CS_LAGUERRE ? "target" : exact ? "closed_form" : "interior_lattice", ref_flux,
                        r.D_flux / ref_flux - 1);
                fprintf(csv, "%s,%d,%d,%d,%c,%s,half_time,%.10g,crank_eq6,1,%.6e\n", kinds[k], p.dim, p.n, layers[k],
                        axis_name[ax], cname, r.D_half, r.D_half - 1);
                if (rule == CS_LAGUERRE && (!strcmp(kinds[k], "square") || !strcmp(kinds[k], "sc"))) {
                    gh = ghost_sheet_D(layers[k], 2, 1.0);
                    fprintf(csv, "%s,%d,%d,%d,%c,%s,half_time,%.10g,ghost_cell_series,%.10g,%.6e\n", kinds[k], p.dim,
                            p.n, layers[k], axis_name[ax], cname, r.D_half, gh, r.D_half / gh - 1);
                }
                printf("  %c %-8s steady flux D_m %.15f (%s %.15f: %+.1e)  half time D_m %.6f (Crank %+.3f%%", axis_name[ax],
                       cname, r.D_flux, rule == CS_LAGUERRE ? "target" : exact ? "closed form" : "interior lattice", ref_flux, r.D_flux / ref_flux - 1,
                       r.D_half, 100 * (r.D_half - 1));
                if (gh == gh) printf("; ghost-cell series %.6f: %+.1e", gh, r.D_half / gh - 1);
                printf(")\n");
            }
        free(ci); free(cj);
        cs_cells_free(&c);
        cs_packing_free(&p);
        fflush(stdout);
    }
    return sup_close_out(csv, path) != 0 || bad;
}

/* ---- parts 2 and 3: the cylinder and the sphere --------------------------------------- */

typedef struct curve {
    double a, max_err, tau_max, mid_err, late_err, measure_err, seconds; /* mid: tau >= 0.01, late: >= 0.05 */
    double half_err;        /* D_m from the half time (tau_1/2 a^2 / t_1/2), relative to the target 1 */
    double bound;           /* the lower bound on max_err of any finite boundary conductance (see curve_run) */
    long steps;
    int n, nplanes;
} curve;

/* The cells of p clipped by the planes, held at 0 on them, 1 inside; Crank-Nicolson on
   the growing time grid to tau = 1; the largest |M_t/M_inf - Crank| (and over tau >= 0.01,
   >= 0.05). sphere: cd_sphere_loss, else cd_cylinder_loss, at the radius a of the disc or
   ball of the cells' total measure (the polygon's area is pi a^2 by construction, the
   polyhedron's volume 4/3 pi a^3 (1 + 5e-4 / a^2)). */
static int curve_run(const cs_packing *p, double a, int nplanes, const double *planes, int sphere, double eps,
                     curve *r) {
    double lo[3] = {-a - 1, -a - 1, -a - 1}, hi[3] = {a + 1, a + 1, a + 1}, *plane_c, V, t = 0, t0;
    double tk[3] = {0, 0, 0}, Mk[3] = {0, 0, 0}, tau_h = sphere ? cd_sphere_half_tau() : cd_cylinder_half_tau();
    double t_start = sup_now();
    cs_cells c;
    cs_net q;
    int i, st, np = 2 * p->dim + nplanes;
    long where;
    if (p->dim == 2) { lo[2] = 0; hi[2] = 1; }
    if ((st = cs_cells_build(p, lo, hi, nplanes, planes, &c)) != CD_OK) { cs_cells_free(&c); return st; }
    st = cs_net_build(p, &c, CS_LAGUERRE, 1.0, 0, NULL, NULL, &q);
    plane_c = (double *)cs_alloc((size_t)np, sizeof(double));
    if (st == CD_OK && !plane_c) st = CD_ERR_WORK_SIZE;
    for (i = 0; st == CD_OK && i < np; ++i) plane_c[i] = i < 2 * p->dim ? NAN : 0.0;
    if (st == CD_OK) st = cd_cells_boundary(&c.s, &c.o, 1.0, plane_c, q.k, q.ce, &where);
    free(plane_c);
    V = c.o.stats.total_measure;
    memset(r, 0, sizeof *r);
    /* No concentration exceeds 1, so M_t <= K t with K = sum D A_b / h_b / V, while Crank's
       loss starts as (S/V) 2 sqrt(D t / pi) (S = sum A_b, the surface): their difference
       reaches (S/V)^2 / (pi K) = (S/V) h_H / pi, h_H = S / sum(A_b / h_b), at t = h_H^2 / (pi D).
       That is first order in h/a for any particle model with a finite boundary conductance. */
    {
        double S = 0, Sk = 0;
        for (i = 0; i < c.o.n_bfaces; ++i)
            if (c.o.bf_plane[i] >= 2 * p->dim && c.o.bf_face[i] > 0) {
                S += (double)c.o.bf_face[i];
                Sk += (double)c.o.bf_face[i] / (double)c.o.bf_h[i];
            }
        r->bound = Sk > 0 ? S * S / (V * Sk * PI) : 0;
    }
    r->measure_err = (sphere ? V / (4.0 / 3 * PI * a * a * a) : V / (PI * a * a)) - 1; /* the body against a */
    a = sphere ? cbrt(V / (4.0 / 3 * PI)) : sqrt(V / PI);
    r->a = a; r->n = p->n; r->nplanes = nplanes;
    for (i = 0; i < p->n; ++i) {
        if (q.role[i] != CD_FIXED) q.role[i] = q.k[i] > 0 ? CD_EXPOSED : CD_FREE;
        q.c[i] = 1;
    }
    if (st == CD_OK && !(q.s.work = cs_alloc(q.s.work_bytes = cd_work_bytes(&q.s, CD_CRANK_NICOLSON), 1)))
        st = CD_ERR_WORK_SIZE;
    if (st == CD_OK) st = cd_check(&q.s, &where);
    if (st == CD_OK) st = cd_prepare(&q.s);
    t0 = 0.01 * q.s.dt_max;
    while (st == CD_OK && t < a * a) {
        double dt = eps * t > t0 ? eps * t : t0, M, tau, e;
        if ((st = cd_step(&q.s, CD_CRANK_NICOLSON, dt)) != CD_OK) break;
        t += dt;
        r->steps++;
        M = q.s.released / V;
        tau = t / (a * a);
        e = fabs(M - (sphere ? cd_sphere_loss(tau, 1e-12) : cd_cylinder_loss(tau, 1e-12)));
        if (e > r->max_err) { r->max_err = e; r->tau_max = tau; }
        if (tau >= 0.01 && e > r->mid_err) r->mid_err = e;
        tk[0] = tk[1]; tk[1] = tk[2]; tk[2] = t;
        Mk[0] = Mk[1]; Mk[1] = Mk[2]; Mk[2] = M;
        if (M >= 0.5 && Mk[1] < 0.5 && r->steps >= 3) r->half_err = tau_h * a * a / cs_inverse_quadratic(tk, Mk) - 1;
        if (tau >= 0.05 && e > r->late_err) r->late_err = e;
    }
    r->seconds = sup_now() - t_start;
    cs_net_free(&q);
    cs_cells_free(&c);
    return st;
}

/* The regular polygon of N = ceil(2 pi a / 0.25) tangent half-planes n.x <= b whose area,
   N b^2 tan(pi/N), is pi a^2. *planes allocated here. */
static int circle_planes(double a, double **planes) {
    int N = (int)ceil(2 * PI * a / 0.25), k;
    double b = a * sqrt(PI / (N * tan(PI / N)));
    if (!(*planes = (double *)malloc(sizeof(double) * 3 * (size_t)N))) return -1;
    for (k = 0; k < N; ++k) {
        (*planes)[3 * k] = cos(2 * PI * k / N);
        (*planes)[3 * k + 1] = sin(2 * PI * k / N);
        (*planes)[3 * k + 2] = b;
    }
    return N;
}

/* The polyhedron of tangent planes at N = ceil(4 pi a^2) Fibonacci points (facets of unit area) on the
   sphere of radius a (curve_run compares at the radius of the ball of its volume). */
static int ball_planes(double a, double **planes) {
    int N = (int)ceil(4 * PI * a * a), k;
    double ga = PI * (3 - sqrt(5.0));
    if (!(*planes = (double *)malloc(sizeof(double) * 4 * (size_t)N))) return -1;
    for (k = 0; k < N; ++k) {
        double zk = 1 - (2 * k + 1.0) / N, rk = sqrt(1 - zk * zk);
        (*planes)[4 * k] = rk * cos(ga * k);
        (*planes)[4 * k + 1] = rk * sin(ga * k);
        (*planes)[4 * k + 2] = zk;
        (*planes)[4 * k + 3] = a;
    }
    return N;
}

static double order(double e0, double e1, double a0, double a1) { return log(e0 / e1) / log(a1 / a0); }

static const char *curve_head = "%-10s %8s %9s %7s %9s %8s %6s %8s %9s %6s %9s %6s %10s %6s %7s\n";
static const char *curve_csv_head = "packing,a,particles,planes,max_abs_err,tau_at_max,order,bound,max_abs_err_tau_ge_0.01,"
                                    "order_0.01,max_abs_err_tau_ge_0.05,order_0.05,D_m_half_time_rel_error,"
                                    "order_half,steps\n";

/* One row: the three windows' largest errors, each with its order from the row before. */
static void curve_print(FILE *csv, const char *name, const curve *r, const curve *prev) {
    double o1 = prev ? order(prev->max_err, r->max_err, prev->a, r->a) : NAN;
    double o2 = prev ? order(prev->mid_err, r->mid_err, prev->a, r->a) : NAN;
    double o3 = prev ? order(prev->late_err, r->late_err, prev->a, r->a) : NAN;
    double o4 = prev ? order(fabs(prev->half_err), fabs(r->half_err), prev->a, r->a) : NAN;
    printf("%-10s %8.3f %9d %7d %9.6f %8.5f %6.2f %8.5f %9.6f %6.2f %9.6f %6.2f %+10.3e %6.2f %7.2f\n", name, r->a,
           r->n, r->nplanes, r->max_err, r->tau_max, o1, r->bound, r->mid_err, o2, r->late_err, o3, r->half_err, o4,
           r->seconds);
    fprintf(csv, "%s,%.6f,%d,%d,%.6e,%.6e,%.4f,%.6e,%.6e,%.4f,%.6e,%.4f,%.6e,%.4f,%ld\n", name, r->a, r->n, r->nplanes,
            r->max_err, r->tau_max, o1, r->bound, r->mid_err, o2, r->late_err, o3, r->half_err, o4, r->steps);
}

/* The hexagonal disc of radius R (radius-1 disks, every centre within R of the centre
   disk), links dropped. */
static int hex_disc(double R, cs_packing *p) {
    dem_disc spec = dem_default_disc();
    int n, nl, i;
    spec.radius = R; spec.disk_radius = 1;
    if (dem_disc_counts(&spec, &n, &nl) != DEM_OK || cs_packing_alloc(p, 2, n, nl) != 0) return -1;
    if (dem_disc_build(&spec, p->x, p->y, NULL, n, p->bi, p->bj, nl) != DEM_OK) { cs_packing_free(p); return -1; }
    for (i = 0; i < n; ++i) p->r[i] = 1;
    p->nb = 0;
    cs_packing_box(p);
    return 0;
}

/* The largest centre distance from the origin. */
static double outermost(const cs_packing *p) {
    double m = 0;
    int i;
    for (i = 0; i < p->n; ++i) {
        double d = sqrt(p->x[i] * p->x[i] + p->y[i] * p->y[i] + p->z[i] * p->z[i]);
        if (d > m) m = d;
    }
    return m;
}

/* One body: its clipping planes at radius a, the run, a row (orders from prev). */
static int curve_row(FILE *csv, const char *name, const cs_packing *p, double a, int sphere, int check, curve *r,
                     const curve *prev) {
    double *planes = NULL;
    int N = sphere ? ball_planes(a, &planes) : circle_planes(a, &planes), st;
    memset(r, 0, sizeof *r);
    if (!(a > outermost(p))) { /* a centre on or outside the boundary: no positive h_b */
        fprintf(stderr, "%s: %s a = %g: a centre lies at %g\n", prog, name, a, outermost(p));
        free(planes);
        return 1;
    }
    st = N > 0 ? curve_run(p, a, N, planes, sphere, 0.01, r) : CD_ERR_WORK_SIZE;
    if (st == CD_OK) curve_print(csv, name, r, prev);
    else fprintf(stderr, "%s: %s a = %g: %s\n", prog, name, a, cd_status_message(st));
    if (st == CD_OK && check) {
        curve h;
        if (curve_run(p, a, N, planes, sphere, 0.005, &h) == CD_OK)
            printf("  with eps = 0.005 (half the steps): max_err %+.1e, tau >= 0.05 %+.1e, D_m(t1/2) %+.1e: the time "
                   "error\n", h.max_err - r->max_err, h.late_err - r->late_err, h.half_err - r->half_err);
    }
    free(planes);
    fflush(stdout);
    return st != CD_OK;
}

/* The disc cut from the hexagonal packing, R = 10 .. 160: the circle at a_cells =
   sqrt(N 2 sqrt(3) / pi) (the disc of the particles' hexagonal cells, rim included, as
   section 5 of docs/VALIDATION.md), and at R + 1 (the rim particles' outer edge). */
static int part_cylinder(const char *out, int check) {
    static const double radii[5] = {10, 20, 40, 80, 160};
    static const char *const names[2] = {"hex_acells", "hex_R+1"};
    char path[1024];
    FILE *csv = sup_open_out(out, "laguerre_cylinder.csv", path, sizeof path);
    int k, def, bad = 0;
    if (!csv) return 1;
    fprintf(csv, "%s", curve_csv_head);
    printf("cylinder: hexagonal disc, cells clipped by the circle of radius a, rim exposed through its boundary faces\n");
    printf(curve_head, "packing", "a", "particles", "planes", "max_err", "at tau", "order", "bound", "tau>=.01", "order",
           "tau>=.05", "order", "D_m(t1/2)", "order", "seconds");
    for (def = 0; def < 2; ++def) {
        curve prev;
        for (k = 0; k < 5; ++k) {
            cs_packing p;
            curve r;
            double a;
            if (hex_disc(radii[k], &p) != 0) return 1;
            a = def == 0 ? sqrt(p.n * 2 * CS_SQRT3 / PI) : radii[k] + 1;
            if (curve_row(csv, names[def], &p, a, 0, check && def == 0 && radii[k] == 40, &r, k ? &prev : NULL)) bad = 1;
            prev = r;
            cs_packing_free(&p);
        }
    }
    return sup_close_out(csv, path) != 0 || bad;
}

/* The FCC spheres (radius 1, nearest neighbours 2) whose centre is within R of the origin,
   a lattice site. */
static int fcc_ball(double R, cs_packing *p) {
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    double ac = 2 * CS_SQRT2;
    int m = (int)ceil(R / ac) + 1, pass, i, j, k, b, n = 0;
    for (pass = 0; pass < 2; ++pass) {
        if (pass == 1 && cs_packing_alloc(p, 3, n, 0) != 0) return -1;
        n = 0;
        for (i = -m; i <= m; ++i)
            for (j = -m; j <= m; ++j)
                for (k = -m; k <= m; ++k)
                    for (b = 0; b < 4; ++b) {
                        double x = ac * (i + basis[b][0]), y = ac * (j + basis[b][1]), z = ac * (k + basis[b][2]);
                        if (x * x + y * y + z * z > R * R * (1 + 1e-12)) continue;
                        if (pass == 1) { p->x[n] = x; p->y[n] = y; p->z[n] = z; p->r[n] = 1; }
                        ++n;
                    }
    }
    cs_packing_box(p);
    return 0;
}

/* The spheres of pk whose centre is within R of the box centre, centred there; *V the
   sum of their Laguerre cells in pk (cells of pk in pc). */
static int random_ball(const cs_packing *pk, const cs_cells *pc, double R, cs_packing *p, double *V) {
    double c[3];
    int i, k, n = 0, pass;
    for (k = 0; k < 3; ++k) c[k] = 0.5 * (pk->lo[k] + pk->hi[k]);
    *V = 0;
    for (pass = 0; pass < 2; ++pass) {
        if (pass == 1 && cs_packing_alloc(p, 3, n, 0) != 0) return -1;
        n = 0;
        for (i = 0; i < pk->n; ++i) {
            double dx = pk->x[i] - c[0], dy = pk->y[i] - c[1], dz = pk->z[i] - c[2];
            if (dx * dx + dy * dy + dz * dz > R * R) continue;
            if (pass == 1) { p->x[n] = dx; p->y[n] = dy; p->z[n] = dz; p->r[n] = pk->r[i]; *V += (double)pc->o.measure[i]; }
            ++n;
        }
    }
    cs_packing_box(p);
    return 0;
}

/* Balls cut from FCC (R = 4 .. 32) and from the random packing pack3d_r2 (R = 4, 8 (16
   with --big) mean diameters), clipped at a_cells: the ball of the particles' cells in
   the packing they were cut from (FCC: N 4 sqrt(2), the rhombic dodecahedron; random: the
   sum of their Laguerre cells in the packing). */
static int part_sphere(const char *keep, const char *out, int big, int check) {
    static const double fcc_R[4] = {4, 8, 16, 32};
    char path[1024];
    FILE *csv = sup_open_out(out, "laguerre_sphere.csv", path, sizeof path);
    cs_packing pk;
    cs_cells pc;
    curve prev, r;
    int k, bad = 0, st;
    if (!csv) return 1;
    fprintf(csv, "%s", curve_csv_head);
    printf("sphere: cells clipped by the ball of radius a (a polyhedron of its volume), surface exposed through the "
           "boundary faces\n");
    printf(curve_head, "packing", "a", "particles", "planes", "max_err", "at tau", "order", "bound", "tau>=.01", "order",
           "tau>=.05", "order", "D_m(t1/2)", "order", "seconds");
    for (k = 0; k < 4; ++k) {
        cs_packing p;
        if (fcc_ball(fcc_R[k], &p) != 0) return 1;
        if (curve_row(csv, "fcc", &p, cbrt(3 * p.n * 4 * CS_SQRT2 / (4 * PI)), 1, check && k == 2, &r, k ? &prev : NULL))
            bad = 1;
        prev = r;
        cs_packing_free(&p);
    }
    if ((st = packing_get(keep, 3, 2, big ? 40 : 20, &pk)) != DEM_OK) {
        fprintf(stderr, "%s: %s\n", prog, dem_status_message(st));
        return 1;
    }
    if ((st = cs_cells_build(&pk, NULL, NULL, 0, NULL, &pc)) != CD_OK) {
        fprintf(stderr, "%s: pack3d_r2 cells: %s\n", prog, cd_status_message(st));
        return 1;
    }
    for (k = 0; k < (big ? 3 : 2); ++k) {
        cs_packing p;
        double V;
        if (random_ball(&pk, &pc, 1.5 * (4 << k), &p, &V) != 0) return 1;
        if (curve_row(csv, "pack3d_r2", &p, cbrt(3 * V / (4 * PI)), 1, 0, &r, k ? &prev : NULL)) bad = 1;
        prev = r;
        cs_packing_free(&p);
    }
    cs_cells_free(&pc);
    cs_packing_free(&pk);
    return sup_close_out(csv, path) != 0 || bad;
}

/* ---- main -------------------------------------------------------------------------- */

int main(int argc, char **argv) {
    static const char *const parts[4] = {"sheet", "lattice", "cylinder", "sphere"};
    const char *part = "sheet,lattice,cylinder,sphere", *out = "out", *data = "examples/data", *write_dir = "", *keep = "";
    int big = 0, check = 0, bad = 0, st;
    double t0 = sup_now();
    sup_option opts[] = {
        {"--part", SUP_OPT_STRING, &part, NULL, 0, "what to run: a comma list of sheet, lattice, cylinder, sphere", SUP_RANGE_NONE, 0, 0},
        {"--data", SUP_OPT_STRING, &data, NULL, 0, "folder of the shipped packings", SUP_RANGE_NONE, 0, 0},
        {"--out", SUP_OPT_STRING, &out, NULL, 0, "output folder", SUP_RANGE_NONE, 0, 0},
        {"--big", SUP_OPT_INT, &big, NULL, 0, "1: also the 3D packings 40 mean diameters thick (about 3 minutes each "
         "to pack) and a ball of 16 mean diameters", SUP_MIN | SUP_MAX, 0, 1},
        {"--check-integrator", SUP_OPT_INT, &check, NULL, 0, "1: also the half time by Euler at the stability limit "
         "(one packing) and the cylinder at R = 40 with half the time steps", SUP_MIN | SUP_MAX, 0, 1},
        {"--keep-packings", SUP_OPT_STRING, &keep, NULL, 0, "folder: the 3D packings made here are written there, "
         "and read from there when present (\"\": made each run)", SUP_RANGE_NONE, 0, 0},
        {"--write-samples", SUP_OPT_STRING, &write_dir, NULL, 0, "make the dem_random_pack samples into this folder and "
         "stop", SUP_RANGE_NONE, 0, 0},
    };
    st = sup_parse(argc, argv, prog, "Laguerre-cell conductances on random packings, the cylinder and the sphere "
                   "against Crank (issue 12).", opts, (int)(sizeof opts / sizeof opts[0]));
    if (st) return st > 0 ? 0 : 2;
    if (*write_dir) return write_samples(write_dir);
    if (!sup_list_valid(prog, "part", part, parts, 4)) return 2;
    if (sup_list_has(part, "sheet") && !samples_present(data)) return 1;
    if (sup_mkdir_p(out)) return 1;
    if (sup_list_has(part, "sheet")) bad |= part_sheet(data, keep, out, big, check);
    if (sup_list_has(part, "lattice")) bad |= part_lattice(out);
    if (sup_list_has(part, "cylinder")) bad |= part_cylinder(out, check);
    if (sup_list_has(part, "sphere")) bad |= part_sphere(keep, out, big, check);
    printf("%s: %.1f s; wrote %s/laguerre_{sheet,lattice,cylinder,sphere}.csv\n", prog, sup_now() - t0, out);
    if (sup_check_stdout(prog) != 0) bad = 1;
    return bad ? 1 : 0;
}
