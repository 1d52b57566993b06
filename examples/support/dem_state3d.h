/* dem_state3d.h - saving and restoring a prepared 3D system of dem.h
 *                 (dem_system3d), so that a run stopped at a step boundary
 *                 continues to the bit: the 3D counterpart of dem.h's
 *                 dem_state_bytes / dem_state_save / dem_state_load.
 *
 * Part of the coaldiff example support code. C99 and C++11. Include it
 * AFTER dem.h: it reads the 3D work block's layout (dem__work3d) and the
 * prepared record (s->prep), so it belongs to the dem.h it ships with.
 *
 * What a prepared 3D system carries from step to step outside the caller's
 * arrays: each sphere's and wall's position at the last Verlet list rebuild
 * (the work block's xref, wref) and the counters t, n_broken,
 * n_broken_total, n_touching, rebuilds. A host saves this with all its
 * arrays (positions, velocities, quaternions, angular velocities, forces
 * and torques; bonds with rest, frame and broken; walls with their points,
 * velocities and forces; the contact list with n, i, j, bond and ut) and
 * restores both into a system built the same way: sup_dem_state_load3d
 * stands in for dem_prepare3d (which would rebuild the list and evaluate the
 * forces afresh, a different next step). The bytes are this build's memory
 * (dem_real, byte order): read them back with the same build.
 *
 *   size_t sup_dem_state_bytes3d(&s)
 *       bytes of the state for the present counts (0: a count negative or
 *       the size would overflow)
 *   int sup_dem_state_save3d(&s, buf, bytes)
 *       DEM_OK; the views' statuses, DEM_ERR_WORK_SIZE, DEM_ERR_NOT_PREPARED
 *       (not prepared for these counts), DEM_ERR_INVALID_ARGUMENT (buf NULL),
 *       DEM_ERR_CAPACITY (bytes too few); nothing written on failure
 *   int sup_dem_state_load3d(&s, buf, bytes)
 *       DEM_OK, and the system is prepared; dem_check3d's statuses,
 *       DEM_ERR_INVALID_ARGUMENT (buf NULL, bytes not sup_dem_state_bytes3d,
 *       another build's or other counts' state, a counter out of range),
 *       DEM_ERR_NOT_PREPARED (the contact list is not one dem.h writes),
 *       DEM_ERR_BAD_STATE (a saved position not finite); on failure nothing
 *       is written and the system is not prepared
 */
#ifndef SUP_DEM_STATE3D_H
#define SUP_DEM_STATE3D_H

#include <limits.h>
#include <stdint.h>
#include <string.h>

#define SUP_DEM_STATE3D_TAG_ 0x44454d33u /* "DEM3" */
#define SUP_DEM_STATE3D_HEAD_ 72         /* tag, dem_real's size, seven counters, t */

static inline size_t sup_dem_state_bytes3d(const dem_system3d *s) {
    size_t R = sizeof(dem_real), lim;
    if (!s || s->p.n < 0 || s->b.n < 0 || s->w.n < 0) return 0;
    lim = (SIZE_MAX - SUP_DEM_STATE3D_HEAD_) / R / 8;
    if ((size_t)s->p.n > lim || (size_t)s->w.n > lim) return 0;
    return SUP_DEM_STATE3D_HEAD_ + R * 3 * ((size_t)s->p.n + (size_t)s->w.n);
}

static inline void sup_dem_state_put3d_(unsigned char *p, int k, long long v) { memcpy(p + 8 * k, &v, sizeof v); }
static inline long long sup_dem_state_take3d_(const unsigned char *p, int k) {
    long long v;
    memcpy(&v, p + 8 * k, sizeof v);
    return v;
}

static inline int sup_dem_state_save3d(const dem_system3d *s, void *buf, size_t bytes) {
    dem__work3d wk;
    unsigned char *p = (unsigned char *)buf;
    size_t need, R = sizeof(dem_real);
    unsigned tag[2];
    int st;
    if ((st = dem__check_views3d(s)) != DEM_OK) return st;
    if ((st = dem__work_of3d(s, &wk)) != DEM_OK) return st;
    if (!s->prep.done || s->prep.n != s->p.n || s->prep.nb != s->b.n || s->prep.nw != s->w.n ||
        s->prep.cap != s->c.cap)
        return DEM_ERR_NOT_PREPARED;
    need = sup_dem_state_bytes3d(s);
    if (!buf || need == 0) return DEM_ERR_INVALID_ARGUMENT;
    if (bytes < need) return DEM_ERR_CAPACITY;
    tag[0] = SUP_DEM_STATE3D_TAG_; tag[1] = (unsigned)R;
    memcpy(p, tag, sizeof tag);
    sup_dem_state_put3d_(p + 8, 0, s->p.n); sup_dem_state_put3d_(p + 8, 1, s->b.n);
    sup_dem_state_put3d_(p + 8, 2, s->w.n); sup_dem_state_put3d_(p + 8, 3, s->n_broken);
    sup_dem_state_put3d_(p + 8, 4, s->n_broken_total); sup_dem_state_put3d_(p + 8, 5, s->n_touching);
    sup_dem_state_put3d_(p + 8, 6, s->rebuilds);
    memcpy(p + 64, &s->t, sizeof s->t);
    p += SUP_DEM_STATE3D_HEAD_;
    memcpy(p, wk.xref, R * 3 * (size_t)s->p.n);
    memcpy(p + R * 3 * (size_t)s->p.n, wk.wref, R * 3 * (size_t)s->w.n);
    return DEM_OK;
}

/* The contact list is one dem.h could have written: n within cap, i
   increasing, j a later sphere or a wall, bond -1 or a bond joining the pair. */
static inline int sup_dem_list_valid3d_(const dem_system3d *s) {
    int k, prev = 0;
    if (s->c.n < 0 || s->c.n > s->c.cap) return 0;
    for (k = 0; k < s->c.n; ++k) {
        int a = s->c.i[k], c = s->c.j[k], b = s->c.bond[k];
        if (a < prev || a >= s->p.n || c >= s->p.n || (c >= 0 && c <= a) || c < -s->w.n) return 0;
        if (b < -1 || b >= s->b.n) return 0;
        if (b >= 0 && !((s->b.i[b] == a && s->b.j[b] == c) || (s->b.i[b] == c && s->b.j[b] == a))) return 0;
        prev = a;
    }
    return 1;
}

static inline int sup_dem_state_load3d(dem_system3d *s, const void *buf, size_t bytes) {
    dem__work3d wk;
    const unsigned char *p = (const unsigned char *)buf;
    size_t R = sizeof(dem_real), e, nx;
    unsigned tag[2];
    long long t7[7];
    double t;
    dem_real v;
    int st, k;
    if (s) s->prep.done = 0;
    if ((st = dem_check3d(s, NULL)) != DEM_OK) return st;
    if (!buf || bytes != sup_dem_state_bytes3d(s)) return DEM_ERR_INVALID_ARGUMENT;
    memcpy(tag, p, sizeof tag);
    for (k = 0; k < 7; ++k) t7[k] = sup_dem_state_take3d_(p + 8, k);
    memcpy(&t, p + 64, sizeof t);
    if (tag[0] != SUP_DEM_STATE3D_TAG_ || tag[1] != (unsigned)R || t7[0] != s->p.n || t7[1] != s->b.n ||
        t7[2] != s->w.n || t7[3] < 0 || t7[3] > s->b.n || t7[4] < 0 || t7[4] > LONG_MAX || t7[5] < 0 ||
        t7[5] > INT_MAX || t7[6] < 0 || t7[6] > LONG_MAX || !(t - t == 0))
        return DEM_ERR_INVALID_ARGUMENT;
    if (!sup_dem_list_valid3d_(s)) return DEM_ERR_NOT_PREPARED;
    nx = 3 * ((size_t)s->p.n + (size_t)s->w.n);
    for (e = 0; e < nx; ++e) {
        memcpy(&v, p + SUP_DEM_STATE3D_HEAD_ + R * e, R);
        if (!((double)v - (double)v == 0)) return DEM_ERR_BAD_STATE;
    }
    dem__work_of3d(s, &wk);
    memcpy(wk.xref, p + SUP_DEM_STATE3D_HEAD_, R * 3 * (size_t)s->p.n);
    memcpy(wk.wref, p + SUP_DEM_STATE3D_HEAD_ + R * 3 * (size_t)s->p.n, R * 3 * (size_t)s->w.n);
    s->n_broken = (int)t7[3]; s->n_broken_total = (long)t7[4]; s->n_touching = (int)t7[5];
    s->rebuilds = (long)t7[6]; s->t = t;
    s->prep.n = s->p.n; s->prep.nb = s->b.n; s->prep.nw = s->w.n; s->prep.cap = s->c.cap;
    s->prep.k = dem__stiffest3d(&s->prm); s->prep.kr = dem__stiffest_rot3d(&s->prm);
    if (dem__critical_dt3d(s, s->prep.k, s->prep.kr, &s->prep.dt_crit) != DEM_OK) s->prep.dt_crit = 0;
    s->prep.done = 1;
    return DEM_OK;
}

#endif /* SUP_DEM_STATE3D_H */
