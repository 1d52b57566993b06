/* crush3d_restart.h - the checkpoint of examples/crush3d.c's scene
   (crush3d_scene.h): its named parts, and saving and resuming through
   crush_ckpt.h (the options, the file, the CSV's continuation) with the 3D
   system's state from support/dem_state3d.h. Include after crush3d_scene.h,
   support/checkpoint.h and support/dem_state3d.h.

   WHAT A CHECKPOINT HOLDS (with crush3d.c's record and options)
   Every array of the DEM: the spheres' positions, velocities, quaternions,
   angular velocities, forces and torques; the bonds' rest lengths, frames
   and broken flags; the platens' points, velocities and forces; the contact
   list (n, i, j, bond, the tangential springs); sup_dem_state_save3d's block
   (the list's reference positions and the counters). The diffusion of both
   systems: concentrations, conductances, k_env, c_env, roles, the intact
   bonds per sphere, released, rounding, dt_max (recomputed by cd_prepare on
   resuming, and it must come out as saved) and last_iterations. */
#ifndef CRUSH3D_RESTART_H
#define CRUSH3D_RESTART_H

#include "crush_ckpt.h"

#define C3_CKPT_SCALARS 8

/* The scene's parts; scal: C3_CKPT_SCALARS doubles of the caller's. */
static inline void c3_ckpt_scene_parts(c3_scene *sc, crush_ckpt_part *p, int *n, double *scal) {
    size_t np = (size_t)sc->np, nb = (size_t)sc->nb, cap = (size_t)sc->cap, D = sizeof(double);
    crush_ckpt_part_add(p, n, "dem.x", sc->x, D * np);
    crush_ckpt_part_add(p, n, "dem.y", sc->y, D * np);
    crush_ckpt_part_add(p, n, "dem.z", sc->z, D * np);
    crush_ckpt_part_add(p, n, "dem.vx", sc->vx, D * np);
    crush_ckpt_part_add(p, n, "dem.vy", sc->vy, D * np);
    crush_ckpt_part_add(p, n, "dem.vz", sc->vz, D * np);
    crush_ckpt_part_add(p, n, "dem.qw", sc->qw, D * np);
    crush_ckpt_part_add(p, n, "dem.qx", sc->qx, D * np);
    crush_ckpt_part_add(p, n, "dem.qy", sc->qy, D * np);
    crush_ckpt_part_add(p, n, "dem.qz", sc->qz, D * np);
    crush_ckpt_part_add(p, n, "dem.wx", sc->wx, D * np);
    crush_ckpt_part_add(p, n, "dem.wy", sc->wy, D * np);
    crush_ckpt_part_add(p, n, "dem.wz", sc->wz, D * np);
    crush_ckpt_part_add(p, n, "dem.fx", sc->fx, D * np);
    crush_ckpt_part_add(p, n, "dem.fy", sc->fy, D * np);
    crush_ckpt_part_add(p, n, "dem.fz", sc->fz, D * np);
    crush_ckpt_part_add(p, n, "dem.tx", sc->tx, D * np);
    crush_ckpt_part_add(p, n, "dem.ty", sc->ty, D * np);
    crush_ckpt_part_add(p, n, "dem.tz", sc->tz, D * np);
    crush_ckpt_part_add(p, n, "dem.bond.rest", sc->rest, D * nb);
    crush_ckpt_part_add(p, n, "dem.bond.frame", sc->frame, D * nb * DEM_BOND_FRAME3D);
    crush_ckpt_part_add(p, n, "dem.bond.broken", sc->broken, nb);
    crush_ckpt_contact_parts(p, n, &sc->s.c.n, sc->ci, sc->cj, sc->cb, cap);
    crush_ckpt_part_add(p, n, "dem.contact.utx", sc->utx, D * cap);
    crush_ckpt_part_add(p, n, "dem.contact.uty", sc->uty, D * cap);
    crush_ckpt_part_add(p, n, "dem.contact.utz", sc->utz, D * cap);
    crush_ckpt_part_add(p, n, "dem.wall.px", sc->wpx, sizeof sc->wpx);
    crush_ckpt_part_add(p, n, "dem.wall.py", sc->wpy, sizeof sc->wpy);
    crush_ckpt_part_add(p, n, "dem.wall.pz", sc->wpz, sizeof sc->wpz);
    crush_ckpt_part_add(p, n, "dem.wall.vx", sc->wvx, sizeof sc->wvx);
    crush_ckpt_part_add(p, n, "dem.wall.vy", sc->wvy, sizeof sc->wvy);
    crush_ckpt_part_add(p, n, "dem.wall.vz", sc->wvz, sizeof sc->wvz);
    crush_ckpt_part_add(p, n, "dem.wall.fx", sc->wfx, sizeof sc->wfx);
    crush_ckpt_part_add(p, n, "dem.wall.fy", sc->wfy, sizeof sc->wfy);
    crush_ckpt_part_add(p, n, "dem.wall.fz", sc->wfz, sizeof sc->wfz);
    crush_ckpt_cd_parts(p, n, np, nb, sc->c, sc->g, sc->kenv, sc->cenv, sc->role, sc->nbonds);
    crush_ckpt_part_add(p, n, "cd.ref.c", sc->c_ref, D * np);
    crush_ckpt_part_add(p, n, "cd.ref.g", sc->g_ref, D * nb);
    crush_ckpt_part_add(p, n, "cd.ref.k_env", sc->kenv_ref, D * np);
    crush_ckpt_part_add(p, n, "cd.ref.role", sc->role_ref, np);
    crush_ckpt_part_add(p, n, "cd.scalars", scal, C3_CKPT_SCALARS * D);
}

/* The two diffusion systems' scalars into scal (before a save). */
static inline void c3_ckpt_scene_scalars(const c3_scene *sc, double *scal) {
    crush_ckpt_cd_scalars(&sc->d, &sc->dref, scal);
}

/* The 3D system's state (support/dem_state3d.h) for crush_ckpt.h. */
static inline int c3__save(const void *s, void *b, size_t n) {
    return sup_dem_state_save3d((const dem_system3d *)s, b, n);
}
static inline int c3__load(void *s, const void *b, size_t n) { return sup_dem_state_load3d((dem_system3d *)s, b, n); }

/* Writes the checkpoint of the state at (step, t). 0, or 1 after a message. */
static inline int c3_ckpt_save(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                               FILE *csv, const char *csv_path, long step, double t, const dem_system3d *s) {
    return crush_ckpt_save_with(k, prog, opts, p, n, csv, csv_path, step, t, s, sup_dem_state_bytes3d(s), c3__save);
}

/* Resumes from --restart (crush_ckpt_load_with, both diffusion systems).
   *step: the step to go on from. 0, or 1 after a message. */
static inline int c3_ckpt_load(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                               FILE **csv, const char *csv_path, long *step, c3_scene *sc, const double *scal) {
    return crush_ckpt_load_with(k, prog, opts, p, n, csv, csv_path, step, &sc->d, &sc->dref, scal, &sc->s, c3__load);
}

#endif /* CRUSH3D_RESTART_H */
