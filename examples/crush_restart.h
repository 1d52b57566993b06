/* crush_restart.h - stopping and resuming examples/crush.c and
   examples/crush_fluid.c: the checkpoint of the 2D crushing scene
   (crush_scene.h), its named parts and its DEM state (dem_state_save),
   saved and resumed through crush_ckpt.h (the options, the file, the CSV's
   continuation). Include after crush_scene.h and support/checkpoint.h.

   WHAT A CHECKPOINT HOLDS
   The step and time; every array of the DEM (disks with their forces and
   torques, bonds with rest lengths, angles and broken flags, walls with their
   forces, the contact list with its tangential springs) and dem_state_save's
   block (the list's reference positions, the bonds' tracked angles, the
   counters); the diffusion (concentrations, conductances, k_env, roles,
   c_env, the intact bonds per particle, released and rounding; dt_max is
   recomputed by cd_prepare and must come out as saved); the program's record
   (series, snapshots, next output times, worst errors, VTK frame count); the
   CSV's length and CRC-32 at that moment; crush_fluid adds the gas
   (lbm_populations of every cell, the cell types, the partially saturated
   map, the disks in lattice units and the fluid force on them, the budgets,
   the step count and the layout's parity). On --restart the CSV in --out is
   checked against the saved length and CRC-32, cut back to that length and
   continued; later VTK frames are written again; the figures and series are
   written at the end from the restored record: every output file ends as
   the uninterrupted run's, byte for byte (tests/test_restart.sh). */
#ifndef CRUSH_RESTART_H
#define CRUSH_RESTART_H

#include "crush_ckpt.h"

/* The options a run's state depends on, one "name = value" line each (a
   checkpoint holds them; a resumed run must have the same). */
static inline int crush_ckpt_run_text(char *buf, size_t cap, const crush_run *r) {
    return snprintf(buf, cap,
                    "speed = %.17g\ndp = %.17g\nseed = %d\nspread = %.17g\ntensile = %.17g\nshear = %.17g\n"
                    "kn = %.17g\ndamping = %.17g\nexposure = %s\nt_end = %.17g\ndt_frac = %.17g\n"
                    "csv_every = %.17g\nvtk_every = %.17g\nvtk_format = %s\ngeometry = %s\nn_steps = %ld\n"
                    "dt = %.17g\n",
                    r->p.speed, r->p.dp, r->p.seed, r->p.spread, r->p.tensile, r->p.shear, r->p.kn, r->p.damping,
                    r->exposure, r->t_end, r->dt_frac, r->csv_every, r->vtk_every, r->vtk_format, r->p.geometry,
                    r->n_steps, r->dt);
}

/* The crushing scene's parts: the DEM's and the diffusion's arrays and scalars.
   scal: 8 doubles of the caller's (the diffusion systems' scalars). */
static inline void crush_ckpt_scene_parts(scene *sc, crush_ckpt_part *p, int *n, double *scal) {
    size_t np = (size_t)sc->np, nl = (size_t)sc->nl, cap = (size_t)sc->cap, D = sizeof(double);
    crush_ckpt_part_add(p, n, "dem.x", sc->x, D * np);
    crush_ckpt_part_add(p, n, "dem.y", sc->y, D * np);
    crush_ckpt_part_add(p, n, "dem.vx", sc->vx, D * np);
    crush_ckpt_part_add(p, n, "dem.vy", sc->vy, D * np);
    crush_ckpt_part_add(p, n, "dem.theta", sc->th, D * np);
    crush_ckpt_part_add(p, n, "dem.omega", sc->om, D * np);
    crush_ckpt_part_add(p, n, "dem.fx", sc->fx, D * np);
    crush_ckpt_part_add(p, n, "dem.fy", sc->fy, D * np);
    crush_ckpt_part_add(p, n, "dem.torque", sc->tq, D * np);
    crush_ckpt_part_add(p, n, "dem.bond.rest", sc->rest, D * nl);
    crush_ckpt_part_add(p, n, "dem.bond.ai", sc->ai, D * nl);
    crush_ckpt_part_add(p, n, "dem.bond.aj", sc->aj, D * nl);
    crush_ckpt_part_add(p, n, "dem.bond.broken", sc->broken, nl);
    crush_ckpt_contact_parts(p, n, &sc->s.c.n, sc->ci, sc->cj, sc->cb, cap);
    crush_ckpt_part_add(p, n, "dem.contact.ut", sc->cut, D * cap);
    crush_ckpt_part_add(p, n, "dem.wall.px", sc->wpx, sizeof sc->wpx);
    crush_ckpt_part_add(p, n, "dem.wall.py", sc->wpy, sizeof sc->wpy);
    crush_ckpt_part_add(p, n, "dem.wall.vx", sc->wvx, sizeof sc->wvx);
    crush_ckpt_part_add(p, n, "dem.wall.vy", sc->wvy, sizeof sc->wvy);
    crush_ckpt_part_add(p, n, "dem.wall.fx", sc->wfx, sizeof sc->wfx);
    crush_ckpt_part_add(p, n, "dem.wall.fy", sc->wfy, sizeof sc->wfy);
    crush_ckpt_cd_parts(p, n, np, nl, sc->c, sc->g, sc->kenv, sc->cenv, sc->role, sc->nbonds);
    crush_ckpt_part_add(p, n, "cd.scalars", scal, 8 * D);
    if (sc->c_ref) {
        crush_ckpt_part_add(p, n, "cd.ref.c", sc->c_ref, D * np);
        crush_ckpt_part_add(p, n, "cd.ref.k_env", sc->kenv_ref, D * np);
        crush_ckpt_part_add(p, n, "cd.ref.role", sc->role_ref, np);
    }
}

/* The diffusion systems' scalars into scal[8] (before a save). */
static inline void crush_ckpt_scene_scalars(const scene *sc, double *scal) {
    crush_ckpt_cd_scalars(&sc->d, &sc->dref, scal);
}

/* The 2D system's state (dem_state_save, dem_state_load) for crush_ckpt.h. */
static inline int crush__save(const void *s, void *b, size_t n) { return dem_state_save((const dem_system *)s, b, n); }
static inline int crush__load(void *s, const void *b, size_t n) { return dem_state_load((dem_system *)s, b, n); }

/* Writes the checkpoint of the state at (step, t). 0, or 1 after a message. */
static inline int crush_ckpt_save(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                  FILE *csv, const char *csv_path, long step, double t, const dem_system *s) {
    return crush_ckpt_save_with(k, prog, opts, p, n, csv, csv_path, step, t, s, dem_state_bytes(s), crush__save);
}

/* Resumes from --restart (crush_ckpt_load_with: the reference diffusion
   when the scene has one). *step: the step to go on from. 0, or 1 after a
   message. */
static inline int crush_ckpt_load(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                  FILE **csv, const char *csv_path, long *step, scene *sc, const double *scal) {
    return crush_ckpt_load_with(k, prog, opts, p, n, csv, csv_path, step, &sc->d, sc->c_ref ? &sc->dref : NULL, scal,
                                &sc->s, crush__load);
}

#endif /* CRUSH_RESTART_H */
