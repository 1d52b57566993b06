/* fuzz_geometry.c - libFuzzer target for examples/support/geometry.h.
 *
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -I. tests/fuzz_geometry.c \
 *         -o /tmp/fuzz_geometry
 *   /tmp/fuzz_geometry -max_total_time=60 CORPUS_DIR tests/data
 *
 * For every input: sup_geometry_counts; sup_geometry_read into small fixed
 * buffers; and counts-then-read into buffers of exactly the counted size.
 * Checks: the two agree; errors carry a line inside the input and a message
 * starting with "line N: "; nothing is written on failure; on success every
 * index is in range, no self or duplicate bond, every radius > 0 and finite,
 * x and y finite; and a successful geometry written back with
 * sup_geometry_write_fp reads back bit for bit. Any violation aborts. */
#define _POSIX_C_SOURCE 200809L
#include "examples/support/geometry.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FZ_CAP 16
#define FZ_SENT_D (-4242.0)
#define FZ_SENT_I (-4242)

#define FZ_ASSERT(c)                                                                         \
    do {                                                                                     \
        if (!(c)) {                                                                          \
            fprintf(stderr, "fuzz_geometry.c:%d: invariant failed: %s\n", __LINE__, #c);     \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

static long fz_lines(const char *s, size_t n)
{
    long k = 1;
    size_t i;
    for (i = 0; i < n; i++) k += s[i] == '\n';
    return k;
}

static void fz_check_error(const sup_geometry_error *e, int st, long lines)
{
    char prefix[40];
    FZ_ASSERT(e->status == st);
    FZ_ASSERT(memchr(e->msg, '\0', sizeof e->msg) != NULL);
    if (st == SUP_GEOMETRY_EPARSE || st == SUP_GEOMETRY_EUNSUPPORTED) {
        FZ_ASSERT(e->line >= 1 && e->line <= lines);
        snprintf(prefix, sizeof prefix, "line %ld: ", e->line);
        FZ_ASSERT(strncmp(e->msg, prefix, strlen(prefix)) == 0);
        FZ_ASSERT(strlen(e->msg) > strlen(prefix));
    } else {
        FZ_ASSERT(st == SUP_GEOMETRY_ECAPACITY);
        FZ_ASSERT(e->line == 0);
    }
}

static void fz_check_geometry(int np, const double *x, const double *y, const double *r, int nb,
                              const int *bi, const int *bj)
{
    int k, q;
    FZ_ASSERT(np >= 0 && nb >= 0);
    for (k = 0; k < np; k++) {
        FZ_ASSERT(isfinite(x[k]) && isfinite(y[k]));
        FZ_ASSERT(isfinite(r[k]) && r[k] > 0);
    }
    for (k = 0; k < nb; k++) {
        FZ_ASSERT(bi[k] >= 0 && bi[k] < np && bj[k] >= 0 && bj[k] < np);
        FZ_ASSERT(bi[k] != bj[k]);
    }
    if (nb <= 300)
        for (k = 0; k < nb; k++)
            for (q = 0; q < k; q++)
                FZ_ASSERT(!((bi[k] == bi[q] && bj[k] == bj[q]) ||
                            (bi[k] == bj[q] && bj[k] == bi[q])));
}

/* write in the coaldiff format, read back, compare bit for bit */
static void fz_round_trip(int np, const double *x, const double *y, const double *r,
                          const int *tag, int nb, const int *bi, const int *bj, const int *btag)
{
    char *mem = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&mem, &len);
    sup_geometry_out o;
    sup_geometry_error e;
    size_t sp = (size_t)(np > 0 ? np : 1), sb = (size_t)(nb > 0 ? nb : 1);
    int st, k;
    if (!f) return;
    FZ_ASSERT(sup_geometry_write_fp(f, np, x, y, r, tag, nb, bi, bj, btag) == 0);
    fclose(f);
    memset(&o, 0, sizeof o);
    o.x = (double *)malloc(sp * sizeof(double));
    o.y = (double *)malloc(sp * sizeof(double));
    o.radius = (double *)malloc(sp * sizeof(double));
    o.tag = (int *)malloc(sp * sizeof(int));
    o.bi = (int *)malloc(sb * sizeof(int));
    o.bj = (int *)malloc(sb * sizeof(int));
    o.btag = (int *)malloc(sb * sizeof(int));
    o.cap_work = sup_geometry_work_count(np, nb);
    o.work = (sup_geometry_work *)malloc((o.cap_work + 1) * sizeof(sup_geometry_work));
    o.cap_p = np;
    o.cap_b = nb;
    st = sup_geometry_read(mem, len, &o, &e);
    if (st != SUP_GEOMETRY_OK) fprintf(stderr, "round trip: %s\n", e.msg);
    FZ_ASSERT(st == SUP_GEOMETRY_OK && o.np == np && o.nb == nb);
    for (k = 0; k < np; k++)
        FZ_ASSERT(o.x[k] == x[k] && o.y[k] == y[k] && o.radius[k] == r[k] && o.tag[k] == tag[k]);
    for (k = 0; k < nb; k++)
        FZ_ASSERT(o.bi[k] == bi[k] && o.bj[k] == bj[k] && o.btag[k] == btag[k]);
    free(o.x);
    free(o.y);
    free(o.radius);
    free(o.tag);
    free(o.bi);
    free(o.bj);
    free(o.btag);
    free(o.work);
    free(mem);
}

/* errors only sup_geometry_read can see (they need its scratch memory) */
static int fz_read_only_error(const sup_geometry_error *e)
{
    return e->status == SUP_GEOMETRY_EPARSE &&
           (strstr(e->msg, "duplicate bond") || strstr(e->msg, "is used twice") ||
            strstr(e->msg, "is not in the particle list"));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static double x[FZ_CAP], y[FZ_CAP], r[FZ_CAP];
    static int tag[FZ_CAP], bi[2 * FZ_CAP], bj[2 * FZ_CAP], btag[2 * FZ_CAP];
    static sup_geometry_work work[3 * FZ_CAP];
    const char *buf = (const char *)data;
    long lines = fz_lines(buf, size);
    sup_geometry_error ec, er;
    sup_geometry_out o;
    int stc, str, np = -1, nb = -1, k;

    /* 1. counts */
    stc = sup_geometry_counts(buf, size, &np, &nb, &ec);
    if (stc == SUP_GEOMETRY_OK) {
        FZ_ASSERT(np >= 0 && nb >= 0 && (size_t)np <= size && (size_t)nb <= size);
        FZ_ASSERT(ec.line == 0 && ec.msg[0] == '\0');
    } else {
        fz_check_error(&ec, stc, lines);
    }

    /* 2. read into small fixed buffers */
    for (k = 0; k < FZ_CAP; k++) {
        x[k] = y[k] = r[k] = FZ_SENT_D;
        tag[k] = FZ_SENT_I;
    }
    for (k = 0; k < 2 * FZ_CAP; k++) bi[k] = bj[k] = btag[k] = FZ_SENT_I;
    memset(&o, 0, sizeof o);
    o.x = x;
    o.y = y;
    o.radius = r;
    o.tag = tag;
    o.cap_p = FZ_CAP;
    o.bi = bi;
    o.bj = bj;
    o.btag = btag;
    o.cap_b = 2 * FZ_CAP;
    o.work = work;
    o.cap_work = 3 * FZ_CAP;
    str = sup_geometry_read(buf, size, &o, &er);
    if (stc != SUP_GEOMETRY_OK) {
        /* read sees the same first error */
        FZ_ASSERT(str == stc && er.line == ec.line && strcmp(er.msg, ec.msg) == 0);
    } else if (str == SUP_GEOMETRY_ECAPACITY) {
        fz_check_error(&er, str, lines);
        FZ_ASSERT(o.np == np && o.nb == nb);
        FZ_ASSERT(np > FZ_CAP || nb > 2 * FZ_CAP ||
                  sup_geometry_work_count(np, nb) > 3 * FZ_CAP);
    } else if (str != SUP_GEOMETRY_OK) {
        fz_check_error(&er, str, lines);
        FZ_ASSERT(fz_read_only_error(&er));
    }
    if (str != SUP_GEOMETRY_OK) { /* nothing written */
        for (k = 0; k < FZ_CAP; k++)
            FZ_ASSERT(x[k] == FZ_SENT_D && y[k] == FZ_SENT_D && r[k] == FZ_SENT_D &&
                      tag[k] == FZ_SENT_I);
        for (k = 0; k < 2 * FZ_CAP; k++)
            FZ_ASSERT(bi[k] == FZ_SENT_I && bj[k] == FZ_SENT_I && btag[k] == FZ_SENT_I);
    } else {
        FZ_ASSERT(stc == SUP_GEOMETRY_OK && o.np == np && o.nb == nb);
        FZ_ASSERT(o.format == SUP_GEOMETRY_NATIVE || o.format == SUP_GEOMETRY_GENGEO);
        fz_check_geometry(o.np, x, y, r, o.nb, bi, bj);
        for (k = o.np; k < FZ_CAP; k++) FZ_ASSERT(x[k] == FZ_SENT_D && tag[k] == FZ_SENT_I);
        for (k = o.nb; k < 2 * FZ_CAP; k++) FZ_ASSERT(bi[k] == FZ_SENT_I && btag[k] == FZ_SENT_I);
        fz_round_trip(o.np, x, y, r, tag, o.nb, bi, bj, btag);
    }

    /* 3. counts, then read into exactly sized buffers (no tags wanted) */
    if (stc == SUP_GEOMETRY_OK) {
        size_t sp = (size_t)np, sb = (size_t)nb;
        double *X = (double *)malloc((sp ? sp : 1) * sizeof(double));
        double *Y = (double *)malloc((sp ? sp : 1) * sizeof(double));
        double *R = (double *)malloc((sp ? sp : 1) * sizeof(double));
        int *BI = (int *)malloc((sb ? sb : 1) * sizeof(int));
        int *BJ = (int *)malloc((sb ? sb : 1) * sizeof(int));
        sup_geometry_work *W =
            (sup_geometry_work *)malloc((sp + sb ? sp + sb : 1) * sizeof(sup_geometry_work));
        FZ_ASSERT(X && Y && R && BI && BJ && W);
        for (k = 0; k < np; k++) X[k] = Y[k] = R[k] = FZ_SENT_D;
        for (k = 0; k < nb; k++) BI[k] = BJ[k] = FZ_SENT_I;
        memset(&o, 0, sizeof o);
        o.x = sp ? X : NULL;
        o.y = sp ? Y : NULL;
        o.radius = sp ? R : NULL;
        o.cap_p = np;
        o.bi = sb ? BI : NULL;
        o.bj = sb ? BJ : NULL;
        o.cap_b = nb;
        o.work = sp + sb ? W : NULL;
        o.cap_work = sup_geometry_work_count(np, nb);
        str = sup_geometry_read(buf, size, &o, &er);
        if (str == SUP_GEOMETRY_OK) {
            FZ_ASSERT(o.np == np && o.nb == nb);
            fz_check_geometry(np, X, Y, R, nb, BI, BJ);
        } else {
            fz_check_error(&er, str, lines);
            FZ_ASSERT(fz_read_only_error(&er));
            for (k = 0; k < np; k++)
                FZ_ASSERT(X[k] == FZ_SENT_D && Y[k] == FZ_SENT_D && R[k] == FZ_SENT_D);
            for (k = 0; k < nb; k++) FZ_ASSERT(BI[k] == FZ_SENT_I && BJ[k] == FZ_SENT_I);
        }
        free(X);
        free(Y);
        free(R);
        free(BI);
        free(BJ);
        free(W);
    }
    (void)sup_geometry_format(buf, size);
    return 0;
}
