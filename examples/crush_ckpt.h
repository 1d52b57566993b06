/* crush_ckpt.h - stopping and resuming a crushing scene, the part that does
   not depend on the scene: the options, when a checkpoint is due, the
   checkpoint file (support/checkpoint.h) written from and read into a list
   of named parts, a diffusion system's parts and scalars, and the
   continuation of the CSV. crush_restart.h (the 2D scene of
   examples/crush.c and examples/crush_fluid.c) and crush3d_restart.h (the 3D
   core of examples/crush3d.c) name each scene's parts and its DEM state, and
   include this file; include coaldiff.h, dem.h and support/checkpoint.h
   first.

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

   A CHECKPOINT (crush_ckpt_save_with) holds the options' text, the step and
   time, the CSV's length and CRC-32 at that moment, the DEM's state (the
   section dem.state, saved by the scene's function) and every part. On
   --restart (crush_ckpt_load_with) the file is checked, the options compared,
   the parts loaded, the scene finished from the DEM state by its function,
   and the CSV in --out checked against the saved length and CRC-32, cut back
   to that length and continued. */
#ifndef CRUSH_CKPT_H
#define CRUSH_CKPT_H

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct crush_ckpt {
    double every, stop_at;      /* options; 0: off */
    const char *file, *restart; /* options; NULL: default file, no restart */
    double next;                /* the simulated time of the next periodic checkpoint */
    char path[1024];            /* the checkpoint file */
} crush_ckpt;

/* One named piece of the state: a section of the checkpoint. */
typedef struct crush_ckpt_part {
    const char *name;
    void *data;
    size_t bytes;
} crush_ckpt_part;

#define CRUSH_CKPT_MAX_PARTS 128

/* What saves and restores a scene's DEM state (dem.h's dem_state_save and
   dem_state_load, support/dem_state3d.h's sup_dem_state_save3d and
   sup_dem_state_load3d, through the scene's adapters): bytes at buf of the
   system dem; a DEM status. */
typedef int (*crush_ckpt_save_fn)(const void *dem, void *buf, size_t bytes);
typedef int (*crush_ckpt_load_fn)(void *dem, const void *buf, size_t bytes);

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

/* Appends a part to p[*n] (at most CRUSH_CKPT_MAX_PARTS). */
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

/* The six arrays of a diffusion system every scene saves (np particles, nl
   links): cd.c, cd.g, cd.k_env, cd.c_env, cd.role and cd.intact_bonds. */
static inline void crush_ckpt_cd_parts(crush_ckpt_part *p, int *n, size_t np, size_t nl, double *c, double *g,
                                       double *kenv, double *cenv, unsigned char *role, int *nbonds) {
    size_t D = sizeof(double);
    crush_ckpt_part_add(p, n, "cd.c", c, D * np);
    crush_ckpt_part_add(p, n, "cd.g", g, D * nl);
    crush_ckpt_part_add(p, n, "cd.k_env", kenv, D * np);
    crush_ckpt_part_add(p, n, "cd.c_env", cenv, D * np);
    crush_ckpt_part_add(p, n, "cd.role", role, np);
    crush_ckpt_part_add(p, n, "cd.intact_bonds", nbonds, sizeof(int) * np);
}

/* The contact list's parts every DEM scene saves (cap entries): its count,
   the pairs and the bond each belongs to; the tangential springs are the
   scene's. */
static inline void crush_ckpt_contact_parts(crush_ckpt_part *p, int *n, int *count, int *ci, int *cj, int *cb,
                                            size_t cap) {
    crush_ckpt_part_add(p, n, "dem.contact.n", count, sizeof(int));
    crush_ckpt_part_add(p, n, "dem.contact.i", ci, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.j", cj, sizeof(int) * cap);
    crush_ckpt_part_add(p, n, "dem.contact.bond", cb, sizeof(int) * cap);
}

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

/* The first step of resuming from --restart: the file checked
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

/* After the parts are loaded: a diffusion system's scalars back from v[4]
   (crush_ckpt_cd_scalars' four) and the system prepared again (dt_max must come
   out as saved); what names it in the message. 0, or 1 after a message. */
static inline int crush_ckpt_cd_finish(cd_system *d, const double *v, const char *what, const char *prog,
                                       const char *path) {
    int st;
    if (!(v[3] >= 0 && v[3] <= 2147483647.0)) {
        fprintf(stderr, "%s: %s: the saved diffusion scalars are out of range\n", prog, path);
        return 1;
    }
    d->released = v[0]; d->rounding = v[1]; d->last_iterations = (int)v[3];
    if ((st = cd_prepare(d)) != CD_OK || d->dt_max != v[2]) {
        fprintf(stderr, "%s: %s: the %s does not prepare to its saved state (%s)\n", prog, path, what,
                st ? cd_status_message(st) : "dt_max differs");
        return 1;
    }
    return 0;
}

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

/* The last step of resuming: the CSV at csv_path checked against the saved
   length and CRC, cut back to it and opened for appending into *csv; the
   next periodic checkpoint after t. 0, or 1 after a message. */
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

/* Resumes from --restart: crush_ckpt_read; the diffusion systems' scalars
   back from scal (crush_ckpt_cd_scalars), d and, unless NULL, dref prepared
   again (crush_ckpt_cd_finish); the DEM system dem restored by load from the
   section dem.state (in place of its prepare); crush_ckpt_resume_csv.
   *step: the step to go on from. 0, or 1 after a message. */
static inline int crush_ckpt_load_with(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p,
                                       int n, FILE **csv, const char *csv_path, long *step, cd_system *d,
                                       cd_system *dref, const double *scal, void *dem, crush_ckpt_load_fn load) {
    sup_ckpt_reader r;
    long long pos[2];
    unsigned long long csvinfo[2];
    const void *buf;
    size_t db = 0;
    double t;
    int st = DEM_OK;
    if (crush_ckpt_read(k, prog, opts, p, n, &r, pos, &t, csvinfo)) return 1;
    if (!(buf = sup_ckpt_find(&r, "dem.state", &db)))
        fprintf(stderr, "%s: option --restart: %s: section dem.state is missing\n", prog, k->restart);
    else if (crush_ckpt_cd_finish(d, scal, "diffusion", prog, k->restart) ||
             (dref && crush_ckpt_cd_finish(dref, scal + 4, "reference diffusion", prog, k->restart)))
        buf = NULL;
    else if ((st = load(dem, buf, db)) != DEM_OK)
        fprintf(stderr, "%s: %s: the DEM state is refused: %s\n", prog, k->restart, dem_status_message(st));
    sup_ckpt_reader_free(&r);
    if (!buf || st != DEM_OK) return 1;
    if (pos[0] < 0 || crush_ckpt_resume_csv(k, prog, csv, csv_path, csvinfo, t, (long)pos[0])) return 1;
    *step = (long)pos[0];
    return 0;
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

/* The scalars of the diffusion system d and of the reference dref into
   scal[8] (before a save): released, rounding, dt_max and last_iterations
   of each. */
static inline void crush_ckpt_cd_scalars(const cd_system *d, const cd_system *dref, double *scal) {
    scal[0] = d->released; scal[1] = d->rounding; scal[2] = d->dt_max; scal[3] = d->last_iterations;
    scal[4] = dref->released; scal[5] = dref->rounding; scal[6] = dref->dt_max; scal[7] = dref->last_iterations;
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

/* crush_ckpt_write with the DEM state (db bytes) that save writes of the
   system dem. 0, or 1 after a message. */
static inline int crush_ckpt_save_with(crush_ckpt *k, const char *prog, const char *opts, const crush_ckpt_part *p,
                                       int n, FILE *csv, const char *csv_path, long step, double t, const void *dem,
                                       size_t db, crush_ckpt_save_fn save) {
    void *buf = malloc(db ? db : 1);
    int st;
    if (!buf) {
        fprintf(stderr, "%s: checkpoint at t = %g: out of memory\n", prog, t);
        return 1;
    }
    if ((st = save(dem, buf, db)) != DEM_OK) {
        fprintf(stderr, "%s: checkpoint at t = %g: %s\n", prog, t, dem_status_message(st));
        free(buf);
        return 1;
    }
    st = crush_ckpt_write(k, prog, opts, p, n, csv, csv_path, step, t, buf, db);
    free(buf);
    return st;
}

/* The message and exit status of a run that stopped at a checkpoint. */
static inline int crush_ckpt_stopped(const crush_ckpt *k, const char *prog, double t) {
    int sig = sup_ckpt_signal();
    fprintf(stderr, "%s: stopped at t = %.6g%s%s; resume with --restart %s\n", prog, t, sig ? " on signal " : "",
            sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "", k->path);
    return sig ? 128 + sig : 0;
}

#endif /* CRUSH_CKPT_H */
