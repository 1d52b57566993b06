/* crush3d_run.h - what examples/crush3d.c and examples/crush3d_fluid.c share
   around the core of crush3d_scene.h: the options of the core and of the
   run (C3_RUN_OPTIONS) with the core's defaults (c3_default_params), and the
   writers of the outputs both programs make: the spheres and the bonds as
   VTK XML (c3_write_vtu, with a program's own sphere arrays after the
   common ones), the ParaView series (c3_write_pvd) and a PNG figure
   (c3_write_png). crush3d.c documents every option and output. Include
   after crush3d_scene.h and support/{cli.h, png.h, vtk.h}. */
#ifndef CRUSH3D_RUN_H
#define CRUSH3D_RUN_H

#include <stdio.h>
#include <string.h>

/* The most sphere arrays c3_write_vtu writes: its own eight and a program's. */
#define C3_VTU_ARRAYS 16

/* The core's defaults (crush3d.c says how they were chosen); n: the spheres
   wanted, name: the program's, for messages. */
static c3_params c3_default_params(const char *name, int n) {
    c3_params p;
    memset(&p, 0, sizeof p);
    p.n = n; p.r_min = 0.5; p.r_max = 1; p.seed = 1; p.speed = 0.05; p.kn = 1e4;
    p.tensile = 20; p.shear = 12; p.spread = 0.3; p.damping = 0.7; p.dm = 2; p.facet = 0.5;
    p.name = name;
    return p;
}

/* The option rows both programs share (support/cli.h): the core's (o.p, a
   c3_params) and the run's (o.t_end, o.dt_frac, o.csv_every, o.vtk_every). */
#define C3_RUN_OPTIONS(o)                                                                                              \
    {"--n", SUP_OPT_INT, &(o).p.n, NULL, 0, "spheres wanted in the core (about)", SUP_MIN | SUP_MAX, 50, 2e6},        \
    {"--r-min", SUP_OPT_DOUBLE, &(o).p.r_min, NULL, 0, "smallest sphere radius (m)", SUP_MIN_OPEN | SUP_MAX, 0, 1e3}, \
    {"--r-max", SUP_OPT_DOUBLE, &(o).p.r_max, NULL, 0, "largest sphere radius (m)", SUP_MIN_OPEN | SUP_MAX, 0, 1e3},  \
    {"--seed", SUP_OPT_INT, &(o).p.seed, NULL, 0, "seed of the packing and the bond strengths", SUP_MIN | SUP_MAX,    \
     0, 2147483647},                                                                                                   \
    {"--speed", SUP_OPT_DOUBLE, &(o).p.speed, NULL, 0,                                                                 \
     "platen speed, each platen (m/s; the gap closes at twice this)", SUP_MIN | SUP_MAX, 0, 1e3},                     \
    {"--t-end", SUP_OPT_DOUBLE, &(o).t_end, NULL, 0, "end time (s)", SUP_MIN_OPEN | SUP_MAX, 0, 1e5},                \
    {"--kn", SUP_OPT_DOUBLE, &(o).p.kn, NULL, 0,                                                                       \
     "bond and contact normal stiffness (N/m; ks = 0.2 kn, kt = kb = 0.2 kn r_mean^2, contact kt = 0.25 kn)",         \
     SUP_MIN_OPEN | SUP_MAX, 0, 1e12},                                                                                 \
    {"--tensile", SUP_OPT_DOUBLE, &(o).p.tensile, NULL, 0, "mean bond tensile strength (Pa)",                          \
     SUP_MIN_OPEN | SUP_MAX, 0, 1e12},                                                                                 \
    {"--shear", SUP_OPT_DOUBLE, &(o).p.shear, NULL, 0, "mean bond shear strength (Pa)", SUP_MIN_OPEN | SUP_MAX, 0,    \
     1e12},                                                                                                            \
    {"--spread", SUP_OPT_DOUBLE, &(o).p.spread, NULL, 0,                                                               \
     "bond strength spread: factor uniform in [1 - spread, 1 + spread)", SUP_MIN | SUP_MAX_OPEN, 0, 1},               \
    {"--damping", SUP_OPT_DOUBLE, &(o).p.damping, NULL, 0, "local (Cundall) damping", SUP_MIN | SUP_MAX_OPEN, 0, 1},  \
    {"--dm", SUP_OPT_DOUBLE, &(o).p.dm, NULL, 0, "matrix diffusion coefficient D_m (m^2/s)",                           \
     SUP_MIN_OPEN | SUP_MAX, 0, 1e6},                                                                                  \
    {"--facet", SUP_OPT_DOUBLE, &(o).p.facet, NULL, 0, "side of the outline polygon clipping the cells (mean radii)", \
     SUP_MIN | SUP_MAX, 0.05, 10},                                                                                     \
    {"--dt-frac", SUP_OPT_DOUBLE, &(o).dt_frac, NULL, 0, "mechanical step as a fraction of dem_critical_dt3d",         \
     SUP_MIN_OPEN | SUP_MAX, 0, 0.5},                                                                                  \
    {"--csv-every", SUP_OPT_DOUBLE, &(o).csv_every, NULL, 0, "time between CSV rows and budget checks (s)",           \
     SUP_MIN_OPEN | SUP_MAX, 0, 1e5},                                                                                  \
    {"--vtk-every", SUP_OPT_DOUBLE, &(o).vtk_every, NULL, 0, "time between VTK frames (s)", SUP_MIN_OPEN | SUP_MAX,   \
     0, 1e5}

/* Frame `frame` at time t as DIR/STEM_particles_NNNN.vtu (the spheres as
   points: radius, concentration, cell_volume, intact_bonds, exposed,
   velocity, angular_velocity, force, then the n_extra arrays of the
   program's) and DIR/STEM_bonds_NNNN.vtu (the bonds as VTK_LINE cells:
   intact, strength, face_area). 0, or 1 after a message naming the file. */
static int c3_write_vtu(const c3_scene *sc, const char *dir, const char *stem, int frame, double t, int n_extra,
                        const sup_vtk_array *extra) {
    char path[1024], title[128];
    sup_vtk_array a[C3_VTU_ARRAYS];
    unsigned char *exposed = malloc((size_t)sc->np + 1), *intact = malloc((size_t)sc->nb + 1);
    int na = 0, i, rc = 1;
    if (!exposed || !intact || n_extra < 0 || n_extra > C3_VTU_ARRAYS - 8) { free(exposed); free(intact); return 1; }
    for (i = 0; i < sc->np; ++i) exposed[i] = sc->role[i] == CD_EXPOSED;
    for (i = 0; i < sc->nb; ++i) intact[i] = sc->broken[i] ? 0 : 1;
    a[na++] = sup_vtk_scalar("radius", SUP_VTK_F64, sc->rad);
    a[na++] = sup_vtk_scalar("concentration", SUP_VTK_F64, sc->c);
    a[na++] = sup_vtk_scalar("cell_volume", SUP_VTK_F64, sc->measure);
    a[na++] = sup_vtk_scalar("intact_bonds", SUP_VTK_I32, sc->nbonds);
    a[na++] = sup_vtk_scalar("exposed", SUP_VTK_U8, exposed);
    a[na++] = sup_vtk_vector("velocity", SUP_VTK_F64, sc->vx, sc->vy, sc->vz);
    a[na++] = sup_vtk_vector("angular_velocity", SUP_VTK_F64, sc->wx, sc->wy, sc->wz);
    a[na++] = sup_vtk_vector("force", SUP_VTK_F64, sc->fx, sc->fy, sc->fz);
    for (i = 0; i < n_extra; ++i) a[na++] = extra[i];
    snprintf(title, sizeof title, "coaldiff %s spheres, t = %.17g", stem, t);
    snprintf(path, sizeof path, "%s/%s_particles_%04d.vtu", dir, stem, frame);
    if (sup_vtu_points(path, title, sc->np, sc->x, sc->y, sc->z, na, a) == 0) {
        na = 0;
        a[na++] = sup_vtk_scalar("intact", SUP_VTK_U8, intact);
        a[na++] = sup_vtk_scalar("strength", SUP_VTK_F64, sc->strength);
        a[na++] = sup_vtk_scalar("face_area", SUP_VTK_F64, sc->face);
        snprintf(title, sizeof title, "coaldiff %s bonds, t = %.17g", stem, t);
        snprintf(path, sizeof path, "%s/%s_bonds_%04d.vtu", dir, stem, frame);
        rc = sup_vtu_lines(path, title, sc->np, sc->x, sc->y, sc->z, sc->nb, sc->li, sc->lj, na, a) != 0;
    }
    if (rc) fprintf(stderr, "%s: cannot write %s\n", stem, path);
    free(exposed); free(intact);
    return rc;
}

/* A figure as DIR/FILE, then the image freed; prog names the program in the
   message. 0, or 1 after a message. */
static int c3_write_png(sup_image *im, const char *dir, const char *file, const char *prog) {
    char path[1024];
    int st;
    snprintf(path, sizeof path, "%s/%s", dir, file);
    st = sup_png_write(path, im);
    if (st) fprintf(stderr, "%s: cannot write %s\n", prog, path);
    sup_image_free(im);
    return st ? 1 : 0;
}

/* The ParaView series DIR/STEM.pvd: n frames at times, each of the parts
   files stems[k]_NNNN.exts[k]. 0, or 1 after a message. */
static int c3_write_pvd(const char *dir, const char *stem, int n, const double *times, int parts,
                        const char *const *stems, const char *const *exts) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s.pvd", dir, stem);
    if (sup_pvd_write(path, n, times, parts, stems, exts) != 0) {
        fprintf(stderr, "%s: cannot write %s\n", stem, path);
        return 1;
    }
    return 0;
}

#endif /* CRUSH3D_RUN_H */
