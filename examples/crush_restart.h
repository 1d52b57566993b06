/* crush_restart.h - stopping and resuming examples/crush.c and
   examples/crush_fluid.c: the options, the checkpoint of the crushing scene
   (crush_scene.h) and the continuation of the outputs. Include after
   crush_scene.h and support/checkpoint.h. Without crush_scene.h it gives
   only what does not depend on the 2D scene (the options, crush_ckpt_due,
   crush_ckpt_write, crush_ckpt_read, crush_ckpt_resume_csv,
   crush_ckpt_stopped): examples/crush3d.c's checkpoints use those, with
   the 3D scene's parts in crush3d_restart.h.

   OPTIONS (CRUSH_CKPT_OPTIONS; none is set by default, and then a run writes
   no checkpoint unless it gets SIGINT or SIGTERM)
     --checkpoint-every T  a checkpoint at every multiple of T of simulated time
     --checkpoint-file F   where (default OUT/PROGRAM.ckpt); each checkpoint
                           replaces the last (written to F.tmp, then renamed)
     --stop-at T           a checkpoint at the first step boundary at or after
                           simulated time T, then the program stops (status 0)
     --restart F           resume from F: the same options are required (they
                           are in the checkpoint and compared one by one), and
                           --out must hold the outputs the stopped run wrote
   SIGINT or SIGTERM (Ctrl-C, kill): a checkpoint at the next step boundary,
   then the program stops with status 130 or 143 (128 + the signal); a
   second signal ends it at once.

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

#include <stdio.h>
#include <string.h>
#include <unistd.h>

typedef struct crush_ckpt {
    double every, stop_at;      /* options; 0: off */
    const char *file, *restart; /* options; NULL: default file, no restart */
    double next;                /* the simulated time of the next periodic checkpoint */
    char path[1024];            /* the checkpoint file */
} crush_ckpt;

static inline crush_ckpt crush_ckpt_default(void) {
    crush_ckpt k;
    memset(&k, 0, sizeof k);
    return k;
}

#define CRUSH_CKPT_OPTIONS(k)                                                                                        \
    {"--checkpoint-every", SUP_OPT_DOUBLE, &(k).every, NULL, 0,                                                     \
     "simulated time between checkpoints (s; 0: none; SIGINT and SIGTERM write one and stop)", SUP_MIN | SUP_MAX, 0, \
     1e5},                                                                                                          \
    {"--checkpoint-file", SUP_OPT_STRING, &(k).file, NULL, 0, "the checkpoint file (default OUT/PROGRAM.ckpt)",     \
     SUP_RANGE_NONE, 0, 0},                                                                                         \
    {"--stop-at", SUP_OPT_DOUBLE, &(k).stop_at, NULL, 0,                                                             \
     "write a checkpoint at this simulated time and stop (s; 0: never)", SUP_MIN | SUP_MAX, 0, 1e5},                \
    {"--restart", SUP_OPT_STRING, &(k).restart, NULL, 0,                                                            \
     "resume from this checkpoint (the same options; --out holds the stopped run's outputs)", SUP_RANGE_NONE, 0, 0}

/* One named piece of the state: a section of the checkpoint. */
typedef struct crush_ckpt_part {
    const char *name;
    void *data;
    size_t bytes;
} crush_ckpt_part;

#define CRUSH_CKPT_MAX_PARTS 128

static inline void crush_ckpt_part_add(crush_ckpt_part *p, int *n, const char *name, void *data, size_t bytes) {
    if (*n >= CRUSH_CKPT_MAX_PARTS) return;
    p[*n].name = name; p[*n].data = data; p[*n].bytes = bytes;
    ++*n;
}

/* The checkpoint file's path (--checkpoint-file, else OUT/PROGRAM.ckpt). 0, or 2 after a message. */
static inline int crush_ckpt_setup(crush_ckpt *k, const char *prog, const char *out) {
    int n = k->file ? snprintf(k->path, sizeof k->path, "%s", k->file)
                    : snprintf(k->path, sizeof k->path, "%s/%s.ckpt", out, prog);
    if (n < 0 || (size_t)n >= sizeof k->path) {
        fprintf(stderr, "%s: option --checkpoint-file: the path is too long\n", prog);
        return 2;
    }
    k->next = k->every;
    sup_ckpt_catch_signals();
    return 0;
}

#ifdef CRUSH_SCENE_H /* the 2D crushing scene's parts (crush.c, crush_fluid.c) */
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
    crush_ckpt_part_add(p, n, "dem.contact.n", &sc->s.c.n, sizeof(int));
    crush_ckpt_part_add(p, n, "dem.contact.i", sc->ci, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.j", sc->cj, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.bond", sc->cb, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.ut", sc->cut, D * cap);
    crush_ckpt_part_add(p, n, "dem.wall.px", sc->wpx, sizeof sc->wpx);
    crush_ckpt_part_add(p, n, "dem.wall.py", sc->wpy, sizeof sc->wpy);
    crush_ckpt_part_add(p, n, "dem.wall.vx", sc->wvx, sizeof sc->wvx);
    crush_ckpt_part_add(p, n, "dem.wall.vy", sc->wvy, sizeof sc->wvy);
    crush_ckpt_part_add(p, n, "dem.wall.fx", sc->wfx, sizeof sc->wfx);
    crush_ckpt_part_add(p, n, "dem.wall.fy", sc->wfy, sizeof sc->wfy);
    crush_ckpt_part_add(p, n, "cd.c", sc->c, D * np);
    crush_ckpt_part_add(p, n, "cd.g", sc->g, D * nl);
    crush_ckpt_part_add(p, n, "cd.k_env", sc->kenv, D * np);
    crush_ckpt_part_add(p, n, "cd.c_env", sc->cenv, D * np);
    crush_ckpt_part_add(p, n, "cd.role", sc->role, np);
    crush_ckpt_part_add(p, n, "cd.intact_bonds", sc->nbonds, sizeof(int) * np);
    crush_ckpt_part_add(p, n, "cd.scalars", scal, 8 * D);
    if (sc->c_ref) {
        crush_ckpt_part_add(p, n, "cd.ref.c", sc->c_ref, D * np);
        crush_ckpt_part_add(p, n, "cd.ref.k_env", sc->kenv_ref, D * np);
        crush_ckpt_part_add(p, n, "cd.ref.role", sc->role_ref, np);
    }
}

/* The diffusion systems' scalars into scal[8] (before a save). */
static inline void crush_ckpt_scene_scalars(const scene *sc, double *scal) {
    scal[0] = sc->d.released; scal[1] = sc->d.rounding; scal[2] = sc->d.dt_max; scal[3] = sc->d.last_iterations;
    scal[4] = sc->dref.released; scal[5] = sc->dref.rounding; scal[6] = sc->dref.dt_max;
    scal[7] = sc->dref.last_iterations;
}

/* After the parts are loaded: the diffusion's scalars back, each system prepared
   again (dt_max must come out as saved), and the DEM's state (dem_state_load in
   place of dem_prepare). 0, or 1 after a message. */
static inline int crush_ckpt_scene_finish(scene *sc, const double *scal, const void *dem_state, size_t dem_bytes,
                                          const char *prog, const char *path) {
    int st;
    sc->d.released = scal[0]; sc->d.rounding = scal[1]; sc->d.last_iterations = (int)scal[3];
    if ((st = cd_prepare(&sc->d)) != CD_OK || sc->d.dt_max != scal[2]) {
        fprintf(stderr, "%s: %s: the diffusion does not prepare to its saved state (%s)\n", prog, path,
                st ? cd_status_message(st) : "dt_max differs");
        return 1;
    }
    if (sc->c_ref) {
        sc->dref.released = scal[4]; sc->dref.rounding = scal[5]; sc->dref.last_iterations = (int)scal[7];
        if ((st = cd_prepare(&sc->dref)) != CD_OK || sc->dref.dt_max != scal[6]) {
            fprintf(stderr, "%s: %s: the reference diffusion does not prepare to its saved state (%s)\n", prog, path,
                    st ? cd_status_message(st) : "dt_max differs");
            return 1;
        }
    }
    if ((st = dem_state_load(&sc->s, dem_state, dem_bytes)) != DEM_OK) {
        fprintf(stderr, "%s: %s: the DEM state is refused: %s\n", prog, path, dem_status_message(st));
        return 1;
    }
    return 0;
}

#endif /* CRUSH_SCENE_H */

/* CRC-32 of the first len bytes of the file at path; -1 when it has fewer. */
static inline int crush_ckpt_file_crc(const char *path, long len, unsigned long *crc) {
    unsigned char b[65536];
    FILE *f = fopen(path, "rb");
    long left = len;
    *crc = 0;
    if (!f) return -1;
    while (left > 0) {
        size_t want = left < (long)sizeof b ? (size_t)left : sizeof b, got = fread(b, 1, want, f);
        *crc = sup_crc32(*crc, b, got);
        left -= (long)got;
        if (got < want) break;
    }
    fclose(f);
    return left == 0 ? 0 : -1;
}

/* Periodic, requested (--stop-at) or signalled: whether a checkpoint is due at
   time t (step length dt). *stop: 1 when the program stops after it. */
static inline int crush_ckpt_due(crush_ckpt *k, double t, double dt, int *stop) {
    int due = 0;
    *stop = 0;
    if (sup_ckpt_signal() || (k->stop_at > 0 && t >= k->stop_at - 1e-9 * dt)) { *stop = 1; due = 1; }
    if (k->every > 0 && t >= k->next - 1e-9 * dt) {
        due = 1;
        while (k->next <= t + 1e-9 * dt) k->next += k->every;
    }
    return due;
}

/* Writes the checkpoint of the state at (step, t): the options, the run's
   position, the CSV's length and CRC, the DEM's state (db bytes at dem, the
   section dem.state) and the parts. 0, or 1 after a message. */
static inline int crush_ckpt_write(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                   FILE *csv, const char *csv_path, long step, double t, const void *dem, size_t db) {
    sup_ckpt_writer w;
    char err[4608];
    long long pos[2];
    unsigned long long csvinfo[2];
    unsigned long crc;
    double t0 = sup_now();
    long len;
    int i, st;
    if (fflush(csv) != 0 || (len = ftell(csv)) < 0 || crush_ckpt_file_crc(csv_path, len, &crc)) {
        fprintf(stderr, "%s: checkpoint at t = %g: cannot read back %s\n", prog, t, csv_path);
        return 1;
    }
    pos[0] = step; pos[1] = 0;
    csvinfo[0] = (unsigned long long)len; csvinfo[1] = crc;
    sup_ckpt_begin(&w, prog);
    sup_ckpt_add(&w, "options", opts, strlen(opts));
    sup_ckpt_add(&w, "run.step", pos, sizeof pos);
    sup_ckpt_add(&w, "run.t", &t, sizeof t);
    sup_ckpt_add(&w, "csv", csvinfo, sizeof csvinfo);
    sup_ckpt_add(&w, "dem.state", dem, db);
    for (i = 0; i < n; ++i) sup_ckpt_add(&w, p[i].name, p[i].data, p[i].bytes);
    st = sup_ckpt_write(&w, k->path, err, sizeof err);
    if (st) fprintf(stderr, "%s: %s\n", prog, err);
    else
        fprintf(stderr, "%s: checkpoint at t = %.6g (step %ld): %s, %.2f MB in %.3f s\n", prog, t, step, k->path,
                (double)w.len / 1e6, sup_now() - t0);
    sup_ckpt_writer_free(&w);
    return st ? 1 : 0;
}

#ifdef CRUSH_SCENE_H
/* crush_ckpt_write with the 2D system's state (dem_state_save). */
static inline int crush_ckpt_save(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                  FILE *csv, const char *csv_path, long step, double t, const dem_system *s) {
    size_t db = dem_state_bytes(s);
    void *dem = malloc(db ? db : 1);
    int st;
    if (!dem) {
        fprintf(stderr, "%s: checkpoint at t = %g: out of memory\n", prog, t);
        return 1;
    }
    if ((st = dem_state_save(s, dem, db)) != DEM_OK) {
        fprintf(stderr, "%s: checkpoint at t = %g: %s\n", prog, t, dem_status_message(st));
        free(dem);
        return 1;
    }
    st = crush_ckpt_write(k, prog, opts, p, n, csv, csv_path, step, t, dem, db);
    free(dem);
    return st;
}
#endif

/* The first line that differs between two option texts, for the message. */
static inline void crush_ckpt_first_diff(const char *a, const char *b, char *la, char *lb, size_t cap) {
    while (*a || *b) {
        size_t na = strcspn(a, "\n"), nb = strcspn(b, "\n");
        if (na != nb || strncmp(a, b, na) != 0) {
            snprintf(la, cap, "%.*s", (int)na, a);
            snprintf(lb, cap, "%.*s", (int)nb, b);
            return;
        }
        a += na + (a[na] == '\n');
        b += nb + (b[nb] == '\n');
    }
    la[0] = lb[0] = '\0';
}

/* The first half of resuming from --restart: the file checked
   (sup_ckpt_read), the options compared, the run's position, the CSV's
   length and CRC and the parts loaded; *r stays open for the section
   dem.state (the caller frees it). 0, or 1 after a message (*r freed). */
static inline int crush_ckpt_read(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                  sup_ckpt_reader *r, long long *pos, double *t, unsigned long long *csvinfo) {
    char err[4608], la[256], lb[256];
    const char *saved;
    size_t len = 0;
    int i;
    if (sup_ckpt_read(r, k->restart, prog, err, sizeof err)) {
        fprintf(stderr, "%s: option --restart: %s\n", prog, err);
        return 1;
    }
    saved = (const char *)sup_ckpt_find(r, "options", &len);
    if (!saved || len != strlen(opts) || memcmp(saved, opts, len) != 0) {
        char *copy = (char *)calloc(len + 1, 1);
        if (copy && saved) memcpy(copy, saved, len);
        crush_ckpt_first_diff(copy ? copy : "", opts, la, lb, sizeof la);
        fprintf(stderr, "%s: option --restart: %s was written with '%s', this run has '%s': resume with the "
                "options of the stopped run\n", prog, k->restart, la, lb);
        free(copy);
        sup_ckpt_reader_free(r);
        return 1;
    }
    if (sup_ckpt_get(r, "run.step", pos, 2 * sizeof *pos, err, sizeof err) ||
        sup_ckpt_get(r, "run.t", t, sizeof *t, err, sizeof err) ||
        sup_ckpt_get(r, "csv", csvinfo, 2 * sizeof *csvinfo, err, sizeof err)) {
        fprintf(stderr, "%s: option --restart: %s\n", prog, err);
        sup_ckpt_reader_free(r);
        return 1;
    }
    for (i = 0; i < n; ++i)
        if (sup_ckpt_get(r, p[i].name, p[i].data, p[i].bytes, err, sizeof err)) {
            fprintf(stderr, "%s: option --restart: %s\n", prog, err);
            sup_ckpt_reader_free(r);
            return 1;
        }
    return 0;
}

/* The second half: the CSV at csv_path checked against the saved length and
   CRC, cut back to it and opened for appending into *csv; the next periodic
   checkpoint after t. 0, or 1 after a message. */
static inline int crush_ckpt_resume_csv(crush_ckpt *k, const char *prog, FILE **csv, const char *csv_path,
                                        const unsigned long long *csvinfo, double t, long step) {
    unsigned long crc;
    if (crush_ckpt_file_crc(csv_path, (long)csvinfo[0], &crc) || crc != csvinfo[1]) {
        fprintf(stderr, "%s: option --restart: %s does not begin with the %llu bytes the stopped run had written "
                "(resume in the stopped run's --out)\n", prog, csv_path, csvinfo[0]);
        return 1;
    }
    if (truncate(csv_path, (off_t)csvinfo[0]) != 0 || !(*csv = fopen(csv_path, "ab"))) {
        fprintf(stderr, "%s: cannot continue %s: %s\n", prog, csv_path, strerror(errno));
        return 1;
    }
    while (k->every > 0 && k->next <= t + 1e-9 * t) k->next += k->every;
    if (k->stop_at > 0 && k->stop_at <= t + 1e-9 * t) k->stop_at = 0; /* the stop it was written for */
    fprintf(stderr, "%s: resumed from %s at t = %.6g (step %ld)\n", prog, k->restart, t, step);
    return 0;
}

#ifdef CRUSH_SCENE_H
/* Resumes from --restart: crush_ckpt_read, the DEM's state loaded
   (crush_ckpt_scene_finish does the rest through scal), crush_ckpt_resume_csv.
   *step: the step to go on from. 0, or 1 after a message. */
static inline int crush_ckpt_load(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p, int n,
                                  FILE **csv, const char *csv_path, long *step, scene *sc, const double *scal) {
    sup_ckpt_reader r;
    long long pos[2];
    unsigned long long csvinfo[2];
    const void *dem;
    size_t db = 0;
    double t;
    if (crush_ckpt_read(k, prog, opts, p, n, &r, pos, &t, csvinfo)) return 1;
    dem = sup_ckpt_find(&r, "dem.state", &db);
    if (!dem || crush_ckpt_scene_finish(sc, scal, dem, db, prog, k->restart)) {
        if (!dem) fprintf(stderr, "%s: option --restart: %s: section dem.state is missing\n", prog, k->restart);
        sup_ckpt_reader_free(&r);
        return 1;
    }
    sup_ckpt_reader_free(&r);
    if (crush_ckpt_resume_csv(k, prog, csv, csv_path, csvinfo, t, (long)pos[0])) return 1;
    *step = (long)pos[0];
    return 0;
}
#endif

/* The message and exit status of a run that stopped at a checkpoint. */
static inline int crush_ckpt_stopped(const crush_ckpt *k, const char *prog, double t) {
    int sig = sup_ckpt_signal();
    fprintf(stderr, "%s: stopped at t = %.6g%s%s; resume with --restart %s\n", prog, t, sig ? " on signal " : "",
            sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "", k->path);
    return sig ? 128 + sig : 0;
}

#endif /* CRUSH_RESTART_H */
