/* crush3d_restart.h - the checkpoint of examples/crush3d.c's scene
   (crush3d_scene.h): its named parts, and saving and resuming through
   crush_restart.h's generic half (the options, crush_ckpt_write,
   crush_ckpt_read, crush_ckpt_resume_csv) with the 3D system's state from
   support/dem_state3d.h. Include after crush3d_scene.h, support/checkpoint.h,
   support/dem_state3d.h and crush_restart.h.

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
    crush_ckpt_part_add(p, n, "dem.contact.n", &sc->s.c.n, sizeof(int));
    crush_ckpt_part_add(p, n, "dem.contact.i", sc->ci, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.j", sc->cj, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.bond", sc->cb, sizeof(int) * cap);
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
    crush_ckpt_part_add(p, n, "cd.c", sc->c, D * np);
    crush_ckpt_part_add(p, n, "cd.g", sc->g, D * nb);
    crush_ckpt_part_add(p, n, "cd.k_env", sc->kenv, D * np);
    crush_ckpt_part_add(p, n, "cd.c_env", sc->cenv, D * np);
    crush_ckpt_part_add(p, n, "cd.role", sc->role, np);
    crush_ckpt_part_add(p, n, "cd.intact_bonds", sc->nbonds, sizeof(int) * np);
    crush_ckpt_part_add(p, n, "cd.ref.c", sc->c_ref, D * np);
    crush_ckpt_part_add(p, n, "cd.ref.g", sc->g_ref, D * nb);
    crush_ckpt_part_add(p, n, "cd.ref.k_env", sc->kenv_ref, D * np);
    crush_ckpt_part_add(p, n, "cd.ref.role", sc->role_ref, np);
    crush_ckpt_part_add(p, n, "cd.scalars", scal, C3_CKPT_SCALARS * D);
}

/* The two diffusion systems' scalars into scal (before a save). */
static inline void c3_ckpt_scene_scalars(const c3_scene *sc, double *scal) {
    scal[0] = sc->d.released; scal[1] = sc->d.rounding; scal[2] = sc->d.dt_max; scal[3] = sc->d.last_iterations;
    scal[4] = sc->dref.released; scal[5] = sc->dref.rounding; scal[6] = sc->dref.dt_max;
    scal[7] = sc->dref.last_iterations;
}

/* Writes the checkpoint of the state at (step, t). 0, or 1 after a message. */
static inline int c3_ckpt_save(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                               FILE *csv, const char *csv_path, long step, double t, const dem_system3d *s) {
    size_t db = sup_dem_state_bytes3d(s);
    void *dem = malloc(db ? db : 1);
    int st;
    if (!dem) {
        fprintf(stderr, "%s: checkpoint at t = %g: out of memory\n", prog, t);
        return 1;
    }
    if ((st = sup_dem_state_save3d(s, dem, db)) != DEM_OK) {
        fprintf(stderr, "%s: checkpoint at t = %g: %s\n", prog, t, dem_status_message(st));
        free(dem);
        return 1;
    }
    st = crush_ckpt_write(k, prog, opts, p, n, csv, csv_path, step, t, dem, db);
    free(dem);
    return st;
}

/* After the parts are loaded: the diffusion's scalars back, both systems
   prepared again (dt_max must come out as saved), the DEM's state
   (sup_dem_state_load3d in place of dem_prepare3d). 0, or 1 after a message. */
static inline int c3_ckpt_scene_finish(c3_scene *sc, const double *scal, const void *dem, size_t db, const char *prog,
                                       const char *path) {
    cd_system *sys[2];
    int st, k;
    sys[0] = &sc->d; sys[1] = &sc->dref;
    for (k = 0; k < 2; ++k) {
        const double *v = scal + 4 * k;
        if (!(v[3] >= 0 && v[3] <= 2147483647.0)) {
            fprintf(stderr, "%s: %s: the saved diffusion scalars are out of range\n", prog, path);
            return 1;
        }
        sys[k]->released = v[0]; sys[k]->rounding = v[1]; sys[k]->last_iterations = (int)v[3];
        if ((st = cd_prepare(sys[k])) != CD_OK || sys[k]->dt_max != v[2]) {
            fprintf(stderr, "%s: %s: the %s does not prepare to its saved state (%s)\n", prog, path,
                    k ? "reference diffusion" : "diffusion", st ? cd_status_message(st) : "dt_max differs");
            return 1;
        }
    }
    if ((st = sup_dem_state_load3d(&sc->s, dem, db)) != DEM_OK) {
        fprintf(stderr, "%s: %s: the DEM state is refused: %s\n", prog, path, dem_status_message(st));
        return 1;
    }
    return 0;
}

/* Resumes from --restart (crush_ckpt_read, c3_ckpt_scene_finish,
   crush_ckpt_resume_csv). *step: the step to go on from. 0, or 1 after a message. */
static inline int c3_ckpt_load(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                               FILE **csv, const char *csv_path, long *step, c3_scene *sc, const double *scal) {
    sup_ckpt_reader r;
    long long pos[2];
    unsigned long long csvinfo[2];
    const void *dem;
    size_t db = 0;
    double t;
    if (crush_ckpt_read(k, prog, opts, p, n, &r, pos, &t, csvinfo)) return 1;
    dem = sup_ckpt_find(&r, "dem.state", &db);
    if (!dem || c3_ckpt_scene_finish(sc, scal, dem, db, prog, k->restart)) {
        if (!dem) fprintf(stderr, "%s: option --restart: %s: section dem.state is missing\n", prog, k->restart);
        sup_ckpt_reader_free(&r);
        return 1;
    }
    sup_ckpt_reader_free(&r);
    if (pos[0] < 0 || crush_ckpt_resume_csv(k, prog, csv, csv_path, csvinfo, t, (long)pos[0])) return 1;
    *step = (long)pos[0];
    return 0;
}

#endif /* CRUSH3D_RESTART_H */
