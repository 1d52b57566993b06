/* test_geometry.c - examples/support/geometry.h: the coaldiff geometry format
 * and GenGeo / Esys-Particle .geo files, round trips, real GenGeo output and
 * a list of malformed inputs with the line number each must report. */
#include "examples/support/geometry.h"
#include "tests/check.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ helpers */

#define CAP 64
#define SENT_D (-12345.678)
#define SENT_I (-777)

static double g_x[CAP], g_y[CAP], g_r[CAP];
static int g_tag[CAP], g_bi[CAP], g_bj[CAP], g_btag[CAP];
static sup_geometry_work g_work[2 * CAP];

static void fill_sentinels(void)
{
    int k;
    for (k = 0; k < CAP; k++) {
        g_x[k] = g_y[k] = g_r[k] = SENT_D;
        g_tag[k] = g_bi[k] = g_bj[k] = g_btag[k] = SENT_I;
    }
}

static int sentinels_intact(void)
{
    int k;
    for (k = 0; k < CAP; k++)
        if (g_x[k] != SENT_D || g_y[k] != SENT_D || g_r[k] != SENT_D || g_tag[k] != SENT_I ||
            g_bi[k] != SENT_I || g_bj[k] != SENT_I || g_btag[k] != SENT_I)
            return 0;
    return 1;
}

static sup_geometry_out small_out(void)
{
    sup_geometry_out o;
    memset(&o, 0, sizeof o);
    o.x = g_x;
    o.y = g_y;
    o.radius = g_r;
    o.tag = g_tag;
    o.cap_p = CAP;
    o.bi = g_bi;
    o.bj = g_bj;
    o.btag = g_btag;
    o.cap_b = CAP;
    o.work = g_work;
    o.cap_work = 2 * CAP;
    return o;
}

static int read_text(const char *s, sup_geometry_out *o, sup_geometry_error *e)
{
    *o = small_out();
    fill_sentinels();
    return sup_geometry_read(s, strlen(s), o, e);
}

/* A malformed input: read must fail with status and line, a message that
 * starts with "line L: " and contains substr, and write nothing; counts
 * must agree unless the error needs read's scratch memory (read_only). */
static void expect_bad_n(const char *what, const char *s, size_t len, int status, long line,
                         const char *substr, int read_only)
{
    sup_geometry_out o = small_out();
    sup_geometry_error e;
    char prefix[32];
    int st, np = -1, nb = -1;
    fill_sentinels();
    st = sup_geometry_read(s, len, &o, &e);
    CHECK(st == status, "%s: status %d, expected %d (%s)", what, st, status, e.msg);
    CHECK(e.status == st, "%s: err.status %d vs %d", what, e.status, st);
    CHECK(e.line == line, "%s: line %ld, expected %ld (%s)", what, e.line, line, e.msg);
    snprintf(prefix, sizeof prefix, "line %ld: ", line);
    CHECK(strncmp(e.msg, prefix, strlen(prefix)) == 0, "%s: message '%s'", what, e.msg);
    CHECK(strstr(e.msg, substr) != NULL, "%s: message '%s' lacks '%s'", what, e.msg, substr);
    CHECK(sentinels_intact(), "%s: output arrays written on failure", what);
    st = sup_geometry_counts(s, len, &np, &nb, &e);
    if (read_only)
        CHECK(st == SUP_GEOMETRY_OK, "%s: counts %d (%s)", what, st, e.msg);
    else
        CHECK(st == status && e.line == line, "%s: counts gave %d at line %ld (%s)", what, st,
              e.line, e.msg);
}

#define expect_bad_lit(what, lit, status, line, substr, ro) \
    expect_bad_n(what, lit, sizeof(lit) - 1, status, line, substr, ro)

static void expect_bad(const char *what, const char *s, int status, long line,
                       const char *substr, int read_only)
{
    expect_bad_n(what, s, strlen(s), status, line, substr, read_only);
}

/* replace line `line` (1-based) of text by repl (without '\n'); static buffer */
static const char *with_line(const char *text, int line, const char *repl)
{
    static char out[4096];
    const char *p = text;
    size_t n = 0;
    int k = 1;
    while (*p && k < line) {
        if (*p == '\n') k++;
        out[n++] = *p++;
    }
    n += (size_t)snprintf(out + n, sizeof out - n, "%s", repl);
    while (*p && *p != '\n') p++;
    snprintf(out + n, sizeof out - n, "%s", p);
    return out;
}

/* the first `lines` lines of text */
static const char *first_lines(const char *text, int lines)
{
    static char out[4096];
    size_t n = 0;
    int k = 0;
    while (text[n] && k < lines && n + 1 < sizeof out) {
        if (text[n] == '\n') k++;
        out[n] = text[n];
        n++;
    }
    out[n] = '\0';
    return out;
}

static char g_datadir[1024];

static const char *data_path(const char *name)
{
    static char path[1200];
    snprintf(path, sizeof path, "%s%s", g_datadir, name);
    return path;
}

static void find_datadir(void)
{
    /* $COALDIFF_TEST_DATA/, else next to this source file (tests/data/), else
     * tests/data/ relative to the working directory (the repository root) */
    const char *f = __FILE__, *slash = strrchr(f, '/'), *env = getenv("COALDIFF_TEST_DATA");
    FILE *t;
    if (env && *env) {
        snprintf(g_datadir, sizeof g_datadir, "%s/", env);
        return;
    }
    if (slash) {
        snprintf(g_datadir, sizeof g_datadir, "%.*sdata/", (int)(slash - f + 1), f);
        t = fopen(data_path("native_sample.cdg"), "rb");
        if (t) {
            fclose(t);
            return;
        }
    }
    snprintf(g_datadir, sizeof g_datadir, "tests/data/");
    t = fopen(data_path("native_sample.cdg"), "rb");
    if (t) fclose(t);
    else printf("sample files not found in %s: run from the repository root or set "
                "COALDIFF_TEST_DATA\n", g_datadir);
}

/* ------------------------------------------------------------ base texts */

static const char *NATIVE =
    "coaldiff-geometry 1\n" /* 1 */
    "particles 3\n"         /* 2 */
    "0 0 0.5\n"             /* 3 */
    "1 0 0.5\n"             /* 4 */
    "2 0 0.5\n"             /* 5 */
    "bonds 2\n"             /* 6 */
    "0 1\n"                 /* 7 */
    "1 2\n";                /* 8 */

static const char *GENGEO =
    "LSMGeometry 1.2\n"                /* 1 */
    "BoundingBox 0 0 0.0 5 5 0.0 \n"   /* 2 */
    "PeriodicBoundaries 0 0 0\n"       /* 3 */
    "Dimension 2D\n"                   /* 4 */
    "BeginParticles\n"                 /* 5 */
    "Simple\n"                         /* 6 */
    "3\n"                              /* 7 */
    "1 1 0 0.5 10 1\n"                 /* 8 */
    "2 1 0 0.25 4 1\n"                 /* 9 */
    "3 1 0 0.5 7 2\n"                  /* 10 */
    "EndParticles\n"                   /* 11 */
    "BeginConnect\n"                   /* 12 */
    "2\n"                              /* 13 */
    "10 4 0\n"                         /* 14 */
    "4 7 3\n"                          /* 15 */
    "EndConnect\n";                    /* 16 */

/* ------------------------------------------------------------ tests */

static void test_native_basic(void)
{
    sup_geometry_out o;
    sup_geometry_error e;
    int st = read_text(NATIVE, &o, &e), np = 0, nb = 0;
    CHECK(st == SUP_GEOMETRY_OK, "native: %s", e.msg);
    CHECK(e.status == 0 && e.line == 0 && e.msg[0] == '\0', "err cleared on success");
    CHECK(o.np == 3 && o.nb == 2, "np %d nb %d", o.np, o.nb);
    CHECK(o.format == SUP_GEOMETRY_NATIVE, "format %d", o.format);
    CHECK(g_x[2] == 2 && g_y[2] == 0 && g_r[1] == 0.5, "values");
    CHECK(g_tag[0] == 0 && g_btag[1] == 0, "default tags 0");
    CHECK(g_bi[0] == 0 && g_bj[0] == 1 && g_bi[1] == 1 && g_bj[1] == 2, "bonds");
    CHECK(g_x[3] == SENT_D && g_bi[2] == SENT_I, "nothing past the counts written");
    st = sup_geometry_counts(NATIVE, strlen(NATIVE), &np, &nb, NULL);
    CHECK(st == 0 && np == 3 && nb == 2, "counts %d %d %d", st, np, nb);
    CHECK(sup_geometry_format(NATIVE, strlen(NATIVE)) == SUP_GEOMETRY_NATIVE, "format()");
    CHECK(sup_geometry_format(GENGEO, strlen(GENGEO)) == SUP_GEOMETRY_GENGEO, "format()");
    CHECK(sup_geometry_format("# c\nxyz", 8) == SUP_GEOMETRY_UNKNOWN, "format()");
    CHECK(sup_geometry_format(NULL, 0) == SUP_GEOMETRY_UNKNOWN, "format(NULL)");

    /* comments, blank lines, tabs, CRLF, tags, no final newline */
    st = read_text("\r\n# head\n\n  coaldiff-geometry\t1   # v1\r\n"
                   "particles 2 # two\r\n\r\n"
                   "-1.5e-3 +2 1e2 -4\r\n"
                   "# between\n"
                   ".5 5. 0.125 2147483647\n"
                   "bonds 1\n"
                   "1 0 -2147483648",
                   &o, &e);
    CHECK(st == SUP_GEOMETRY_OK, "lenient layout: %s", e.msg);
    CHECK(o.np == 2 && o.nb == 1, "np %d nb %d", o.np, o.nb);
    CHECK(g_x[0] == -1.5e-3 && g_y[0] == 2 && g_r[0] == 100 && g_tag[0] == -4, "particle 0");
    CHECK(g_x[1] == 0.5 && g_y[1] == 5 && g_r[1] == 0.125 && g_tag[1] == 2147483647, "particle 1");
    CHECK(g_bi[0] == 1 && g_bj[0] == 0 && g_btag[0] == -2147483647 - 1, "bond tag INT_MIN");

    /* empty sections */
    st = read_text("coaldiff-geometry 1\nparticles 0\nbonds 0\n", &o, &e);
    CHECK(st == 0 && o.np == 0 && o.nb == 0, "empty geometry: %s", e.msg);
    st = read_text("coaldiff-geometry 1\nparticles 2\n0 0 1\n3 0 1\nbonds 0\n# end\n", &o, &e);
    CHECK(st == 0 && o.np == 2 && o.nb == 0, "no bonds: %s", e.msg);
}

static void test_gengeo_basic(void)
{
    sup_geometry_out o;
    sup_geometry_error e;
    int st = read_text(GENGEO, &o, &e);
    CHECK(st == SUP_GEOMETRY_OK, "gengeo: %s", e.msg);
    CHECK(o.np == 3 && o.nb == 2 && o.format == SUP_GEOMETRY_GENGEO, "np %d nb %d", o.np, o.nb);
    CHECK(g_x[1] == 2 && g_r[1] == 0.25 && g_tag[2] == 2, "values");
    /* ids 10, 4, 7 are indices 0, 1, 2 */
    CHECK(g_bi[0] == 0 && g_bj[0] == 1 && g_btag[0] == 0, "bond 0: %d %d", g_bi[0], g_bj[0]);
    CHECK(g_bi[1] == 1 && g_bj[1] == 2 && g_btag[1] == 3, "bond 1: %d %d", g_bi[1], g_bj[1]);

    /* version 1.1 without Dimension; tag/btag not wanted; err NULL */
    {
        const char *v11 = "LSMGeometry 1.1\nBoundingBox -1 -1 0 1 1 0\nPeriodicBoundaries 1 0 0\n"
                          "BeginParticles\nSimple\n2\n0 0 0 0.5 -5 0\n1 0 -0 0.5 99 0\n"
                          "EndParticles\nBeginConnect\n1\n99 -5 1\nEndConnect\n";
        o = small_out();
        o.tag = NULL;
        o.btag = NULL;
        fill_sentinels();
        st = sup_geometry_read(v11, strlen(v11), &o, NULL);
        CHECK(st == 0 && o.np == 2 && o.nb == 1, "v1.1: %d", st);
        CHECK(g_bi[0] == 1 && g_bj[0] == 0, "v1.1 bond %d %d", g_bi[0], g_bj[0]);
        CHECK(g_tag[0] == SENT_I && g_btag[0] == SENT_I, "NULL tags not written");
    }
}

static void test_capacity(void)
{
    sup_geometry_out o = small_out();
    sup_geometry_error e;
    int st;
    fill_sentinels();
    o.cap_p = 2;
    st = sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e);
    CHECK(st == SUP_GEOMETRY_ECAPACITY && e.line == 0, "cap_p: %d %s", st, e.msg);
    CHECK(o.np == 3 && o.nb == 2, "needed sizes reported: %d %d", o.np, o.nb);
    CHECK(sentinels_intact(), "nothing written on ECAPACITY");
    o = small_out();
    o.cap_b = 1;
    st = sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e);
    CHECK(st == SUP_GEOMETRY_ECAPACITY && sentinels_intact(), "cap_b: %d", st);
    o = small_out();
    o.cap_work = 4;
    st = sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e);
    CHECK(st == SUP_GEOMETRY_ECAPACITY && sentinels_intact(), "cap_work: %d", st);
    CHECK(sup_geometry_work_count(3, 2) == 5, "work count");
    o = small_out();
    o.cap_work = 5;
    st = sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e);
    CHECK(st == SUP_GEOMETRY_OK, "exact capacities: %s", e.msg);
    o = small_out();
    o.x = NULL;
    fill_sentinels();
    st = sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e);
    CHECK(st == SUP_GEOMETRY_EARG && sentinels_intact(), "NULL x: %d", st);
    o = small_out();
    o.cap_p = -1;
    CHECK(sup_geometry_read(NATIVE, strlen(NATIVE), &o, &e) == SUP_GEOMETRY_EARG, "cap < 0");
    CHECK(sup_geometry_read(NATIVE, strlen(NATIVE), NULL, &e) == SUP_GEOMETRY_EARG, "out NULL");
    CHECK(sup_geometry_counts(NULL, 5, NULL, NULL, &e) == SUP_GEOMETRY_EARG, "buf NULL");
    /* NULL arrays are fine when the counts are 0 */
    memset(&o, 0, sizeof o);
    {
        const char *t0 = "coaldiff-geometry 1\nparticles 0\nbonds 0\n";
        st = sup_geometry_read(t0, strlen(t0), &o, &e);
    }
    CHECK(st == SUP_GEOMETRY_OK, "all NULL for an empty geometry: %s", e.msg);
}

static unsigned long long g_rng = 88172645463325252ULL;
static double urand(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 7;
    g_rng ^= g_rng << 17;
    return (double)(g_rng >> 11) / 9007199254740992.0;
}

/* write with sup_geometry_write_fp, read back with sup_geometry_read */
static char *write_to_memory(int np, const double *x, const double *y, const double *r,
                             const int *tag, int nb, const int *bi, const int *bj,
                             const int *btag, size_t *len)
{
    FILE *f = tmpfile();
    char *buf;
    long n;
    if (!f) return NULL;
    if (sup_geometry_write_fp(f, np, x, y, r, tag, nb, bi, bj, btag) != 0) {
        fclose(f);
        return NULL;
    }
    n = ftell(f);
    rewind(f);
    buf = (char *)malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    *len = (size_t)n;
    return buf;
}

static void test_round_trip(void)
{
    enum { N = 40, M = 50 };
    double x[N], y[N], r[N];
    int tag[N], bi[M], bj[M], btag[M], k, m = 0, trial, nerr = 0;
    for (trial = 0; trial < 20; trial++) {
        sup_geometry_out o;
        sup_geometry_error e;
        size_t len = 0;
        char *buf;
        int st;
        m = 0;
        for (k = 0; k < N; k++) {
            x[k] = (urand() - 0.5) * pow(10, (int)(urand() * 40) - 20);
            y[k] = (urand() - 0.5) * 1e3;
            r[k] = urand() * pow(10, (int)(urand() * 20) - 10) + 1e-300;
            tag[k] = (int)(urand() * 2000) - 1000;
        }
        while (m < M) { /* distinct pairs */
            int i = (int)(urand() * N), j = (int)(urand() * N), q, dup = 0;
            if (i == j) continue;
            for (q = 0; q < m; q++)
                if ((bi[q] == i && bj[q] == j) || (bi[q] == j && bj[q] == i)) dup = 1;
            if (dup) continue;
            bi[m] = i;
            bj[m] = j;
            btag[m] = (int)(urand() * 10);
            m++;
        }
        buf = write_to_memory(N, x, y, r, tag, M, bi, bj, btag, &len);
        CHECK(buf != NULL, "write_fp");
        if (!buf) return;
        o = small_out();
        st = sup_geometry_read(buf, len, &o, &e);
        CHECK(st == 0 && o.np == N && o.nb == M, "round trip read: %s", e.msg);
        for (k = 0; k < N; k++)
            if (g_x[k] != x[k] || g_y[k] != y[k] || g_r[k] != r[k] || g_tag[k] != tag[k]) nerr++;
        for (k = 0; k < M; k++)
            if (g_bi[k] != bi[k] || g_bj[k] != bj[k] || g_btag[k] != btag[k]) nerr++;
        free(buf);
    }
    CHECK(nerr == 0, "round trip: %d values differ (must be bit for bit)", nerr);
    /* write_fp argument checks */
    CHECK(sup_geometry_write_fp(NULL, 0, NULL, NULL, NULL, NULL, 0, NULL, NULL, NULL) == -1,
          "write_fp(NULL)");
}

/* Naive second reading of a GenGeo file: fgets + sscanf, ids mapped by linear
 * search. Returns np (or -1), fills arrays up to cap. */
typedef struct {
    int np, nb;
    double x[2048], y[2048], z[2048], r[2048];
    int id[2048], tag[2048];
    int b1[4096], b2[4096], btag[4096]; /* ids */
} naive_geo;

static int naive_read(const char *path, naive_geo *g)
{
    FILE *f = fopen(path, "r");
    char line[512];
    int state = 0, k = 0;
    if (!f) return -1;
    g->np = g->nb = -1;
    while (fgets(line, sizeof line, f)) {
        if (state == 0 && strncmp(line, "Simple", 6) == 0) state = 1;
        else if (state == 1) {
            g->np = atoi(line);
            state = 2;
            k = 0;
        } else if (state == 2 && k < g->np && k < 2048) {
            if (sscanf(line, "%lf %lf %lf %lf %d %d", &g->x[k], &g->y[k], &g->z[k], &g->r[k],
                       &g->id[k], &g->tag[k]) != 6)
                break;
            k++;
        } else if (state == 2 && strncmp(line, "BeginConnect", 12) == 0) state = 3;
        else if (state == 3) {
            g->nb = atoi(line);
            state = 4;
            k = 0;
        } else if (state == 4 && k < g->nb && k < 4096) {
            if (sscanf(line, "%d %d %d", &g->b1[k], &g->b2[k], &g->btag[k]) != 3) break;
            k++;
        }
    }
    fclose(f);
    return g->np;
}

static int naive_index(const naive_geo *g, int id)
{
    int k;
    for (k = 0; k < g->np; k++)
        if (g->id[k] == id) return k;
    return -1;
}

static naive_geo g_naive;

static void check_real_file(const char *name, int expect_np, int expect_nb, int hex)
{
    sup_geometry g;
    sup_geometry_error e;
    naive_geo *n = &g_naive;
    int st, k, bad = 0, badb = 0, contiguous = 1;
    double worst_gap = 0;
    const char *path = data_path(name);
    st = sup_geometry_load(path, &g, &e);
    CHECK(st == SUP_GEOMETRY_OK, "%s: %s", path, e.msg);
    if (st) return;
    CHECK(g.format == SUP_GEOMETRY_GENGEO, "%s: format %d", name, g.format);
    CHECK(naive_read(path, n) > 0, "%s: naive read", name);
    CHECK(g.np == n->np && g.nb == n->nb, "%s: counts %d %d vs naive %d %d", name, g.np, g.nb,
          n->np, n->nb);
    CHECK(g.np == expect_np && g.nb == expect_nb, "%s: counts %d %d vs %d %d", name, g.np, g.nb,
          expect_np, expect_nb);
    for (k = 0; k < g.np && k < n->np; k++) {
        if (g.x[k] != n->x[k] || g.y[k] != n->y[k] || g.radius[k] != n->r[k] ||
            g.tag[k] != n->tag[k] || n->z[k] != 0)
            bad++;
        if (n->id[k] != k) contiguous = 0;
    }
    for (k = 0; k < g.nb && k < n->nb; k++) {
        int i = naive_index(n, n->b1[k]), j = naive_index(n, n->b2[k]);
        double d;
        if (g.bi[k] != i || g.bj[k] != j || g.btag[k] != n->btag[k]) badb++;
        d = hypot(g.x[g.bi[k]] - g.x[g.bj[k]], g.y[g.bi[k]] - g.y[g.bj[k]]) -
            (g.radius[g.bi[k]] + g.radius[g.bj[k]]);
        if (fabs(d) > worst_gap) worst_gap = fabs(d);
    }
    CHECK(bad == 0, "%s: %d particles differ from the naive reading", name, bad);
    CHECK(badb == 0, "%s: %d bonds differ from the naive reading", name, badb);
    /* GenGeo bonds particles that touch (tolerance 1e-5) */
    CHECK(worst_gap < 1e-5, "%s: bonded particles %g apart", name, worst_gap);
    if (!hex) CHECK(!contiguous, "%s: ids are not 0..N-1 (tests the mapping)", name);
    if (hex) {
        int bottom = 0, top = 0;
        for (k = 0; k < g.np; k++) {
            bottom += g.tag[k] == 2;
            top += g.tag[k] == 3;
            if (g.radius[k] != 0.5) bad++;
        }
        CHECK(bottom == 8 && top == 8 && bad == 0, "%s: rows tagged %d %d", name, bottom, top);
        for (k = 0; k < g.nb; k++)
            if (g.btag[k] != 7) badb++;
        CHECK(badb == 0, "%s: bond tags", name);
        /* the hexagonal block: 8 x 7, 3 neighbours per pair of rows */
        CHECK(g.nb == 7 * 7 + 6 * 15, "%s: %d bonds", name, g.nb);
    }
    /* through the coaldiff format and back */
    {
        size_t len = 0;
        char *buf = write_to_memory(g.np, g.x, g.y, g.radius, g.tag, g.nb, g.bi, g.bj, g.btag,
                                    &len);
        sup_geometry g2;
        FILE *f;
        char tmp[1200];
        const char *dir = getenv("TMPDIR");
        snprintf(tmp, sizeof tmp, "%s/coaldiff_test_geometry_%lu.cdg", dir && *dir ? dir : "/tmp",
                 (unsigned long)clock() ^ (unsigned long)(size_t)&g_rng);
        CHECK(buf != NULL, "write");
        if (buf) {
            f = fopen(tmp, "wb");
            if (f) {
                fwrite(buf, 1, len, f);
                fclose(f);
                st = sup_geometry_load(tmp, &g2, &e);
                CHECK(st == 0 && g2.np == g.np && g2.nb == g.nb, "%s -> native: %s", name,
                      e.msg);
                if (st == 0) {
                    CHECK(memcmp(g2.x, g.x, sizeof(double) * (size_t)g.np) == 0 &&
                              memcmp(g2.radius, g.radius, sizeof(double) * (size_t)g.np) == 0 &&
                              memcmp(g2.bi, g.bi, sizeof(int) * (size_t)g.nb) == 0 &&
                              memcmp(g2.btag, g.btag, sizeof(int) * (size_t)g.nb) == 0,
                          "%s -> native -> same arrays", name);
                    CHECK(g2.format == SUP_GEOMETRY_NATIVE, "format");
                }
                sup_geometry_free(&g2);
                remove(tmp);
            }
        }
        free(buf);
    }
    sup_geometry_free(&g);
}

static void test_real_gengeo(void)
{
    /* made by python3-gengeo 1.4 (Debian): MNTable2D + InsertGenerator2D +
     * generateBonds, and a hexagonal block inserted sphere by sphere */
    check_real_file("gengeo_random2d.geo", 92, 154, 0);
    check_real_file("gengeo_hexblock2d.geo", 56, 139, 1);
}

static void test_native_file(void)
{
    sup_geometry g;
    sup_geometry_error e;
    int st = sup_geometry_load(data_path("native_sample.cdg"), &g, &e);
    CHECK(st == 0, "native_sample.cdg: %s", e.msg);
    if (st) return;
    CHECK(g.np == 4 && g.nb == 3, "counts %d %d", g.np, g.nb);
    CHECK(g.tag[1] == 2 && g.tag[2] == -3 && g.radius[3] == 0.25, "particle values");
    CHECK(g.bi[1] == 1 && g.bj[1] == 2 && g.btag[1] == 7 && g.btag[2] == 0, "bond values");
    CHECK_NEAR(g.y[2], sqrt(0.75), 1e-15, "y[2]");
    sup_geometry_free(&g);
    sup_geometry_free(&g); /* twice is fine */
    st = sup_geometry_load("/nonexistent/dir/file.geo", &g, &e);
    CHECK(st == SUP_GEOMETRY_EIO && e.line == 0 && g.np == 0 && g.x == NULL, "missing file: %s",
          e.msg);
    sup_geometry_free(&g);
    st = sup_geometry_load(g_datadir, &g, &e); /* a directory */
    CHECK(st == SUP_GEOMETRY_EIO && g.x == NULL, "directory: %d %s", st, e.msg);
    sup_geometry_free(&g);
    CHECK(sup_geometry_load(NULL, &g, &e) == SUP_GEOMETRY_EARG, "NULL path");
    CHECK(sup_geometry_load("x", NULL, NULL) == SUP_GEOMETRY_EARG, "NULL g");
}

static void test_malformed_native(void)
{
    const char *N = NATIVE;
    static char big[200000];
    size_t n;

    expect_bad("empty", "", SUP_GEOMETRY_EPARSE, 1, "empty file", 0);
    expect_bad("comments only", "# x\n\n", SUP_GEOMETRY_EPARSE, 2, "empty file", 0);
    expect_bad("unknown format", "\nhello world\n", SUP_GEOMETRY_EPARSE, 2, "unknown format", 0);
    expect_bad("version", with_line(N, 1, "coaldiff-geometry 2"), SUP_GEOMETRY_EUNSUPPORTED, 1,
               "version", 0);
    expect_bad("header words", with_line(N, 1, "coaldiff-geometry 1 x"), SUP_GEOMETRY_EPARSE, 1,
               "header", 0);
    expect_bad("truncated after header", first_lines(N, 1), SUP_GEOMETRY_EPARSE, 1,
               "end of file", 0);
    expect_bad("truncated in particles", first_lines(N, 4), SUP_GEOMETRY_EPARSE, 4,
               "1 of the 3 particles", 0);
    expect_bad("truncated mid-line", "coaldiff-geometry 1\nparticles 3\n0 0 0.5\n1 0",
               SUP_GEOMETRY_EPARSE, 4, "x y radius", 0);
    expect_bad("missing bonds section", first_lines(N, 5), SUP_GEOMETRY_EPARSE, 5, "'bonds M'",
               0);
    expect_bad("missing particles section", "coaldiff-geometry 1\nbonds 0\n",
               SUP_GEOMETRY_EPARSE, 2, "particles N", 0);
    expect_bad("truncated in bonds", first_lines(N, 7), SUP_GEOMETRY_EPARSE, 7,
               "1 of the 2 bonds", 0);
    expect_bad("bad number", with_line(N, 3, "0 0 abc"), SUP_GEOMETRY_EPARSE, 3, "radius", 0);
    expect_bad("NaN", with_line(N, 4, "nan 0 0.5"), SUP_GEOMETRY_EPARSE, 4, "got 'nan'", 0);
    expect_bad("NAN radius", with_line(N, 4, "0 0 NAN"), SUP_GEOMETRY_EPARSE, 4, "radius", 0);
    expect_bad("inf", with_line(N, 5, "0 inf 0.5"), SUP_GEOMETRY_EPARSE, 5, "y must be", 0);
    expect_bad("-infinity", with_line(N, 5, "-infinity 0 0.5"), SUP_GEOMETRY_EPARSE, 5, "x", 0);
    expect_bad("hex float", with_line(N, 3, "0x1p3 0 0.5"), SUP_GEOMETRY_EPARSE, 3, "x", 0);
    expect_bad("overflow", with_line(N, 3, "1e999 0 0.5"), SUP_GEOMETRY_EPARSE, 3, "1e999", 0);
    expect_bad("underflow", with_line(N, 3, "0 0 1e-400"), SUP_GEOMETRY_EPARSE, 3, "radius", 0);
    expect_bad("two points", with_line(N, 3, "1.0.0 0 0.5"), SUP_GEOMETRY_EPARSE, 3, "x", 0);
    expect_bad("trailing junk in number", with_line(N, 3, "1.0x 0 0.5"), SUP_GEOMETRY_EPARSE, 3,
               "x", 0);
    expect_bad("negative radius", with_line(N, 3, "0 0 -1"), SUP_GEOMETRY_EPARSE, 3,
               "radius must be > 0, got '-1'", 0);
    expect_bad("zero radius", with_line(N, 4, "1 0 0"), SUP_GEOMETRY_EPARSE, 4,
               "radius must be > 0", 0);
    expect_bad("float tag", with_line(N, 3, "0 0 0.5 1.5"), SUP_GEOMETRY_EPARSE, 3, "tag", 0);
    expect_bad("tag overflow", with_line(N, 3, "0 0 0.5 99999999999"), SUP_GEOMETRY_EPARSE, 3,
               "tag", 0);
    expect_bad("too many words", with_line(N, 3, "0 0 0.5 1 2"), SUP_GEOMETRY_EPARSE, 3,
               "got 5 words", 0);
    expect_bad("bond index out of range", with_line(N, 7, "0 3"), SUP_GEOMETRY_EPARSE, 7,
               "0..2, got '3'", 0);
    expect_bad("negative bond index", with_line(N, 8, "-1 2"), SUP_GEOMETRY_EPARSE, 8, "'-1'", 0);
    expect_bad("huge bond index", with_line(N, 8, "1 99999999999999999999999"),
               SUP_GEOMETRY_EPARSE, 8, "bond index j", 0);
    expect_bad("float bond index", with_line(N, 7, "0.0 1"), SUP_GEOMETRY_EPARSE, 7,
               "must be an integer", 0);
    expect_bad("self bond", with_line(N, 8, "2 2"), SUP_GEOMETRY_EPARSE, 8, "itself", 0);
    expect_bad("duplicate bond", with_line(N, 8, "1 0 5"), SUP_GEOMETRY_EPARSE, 8,
               "duplicate bond: the same two particles as on line 7", 1);
    expect_bad("duplicate bond later",
               "coaldiff-geometry 1\nparticles 4\n0 0 1\n2 0 1\n4 0 1\n6 0 1\nbonds 4\n"
               "0 1\n2 3\n1 2\n3 2\n",
               SUP_GEOMETRY_EPARSE, 11, "as on line 9", 1);
    expect_bad("bond without particles", "coaldiff-geometry 1\nparticles 0\nbonds 1\n0 1\n",
               SUP_GEOMETRY_EPARSE, 4, "no particles", 0);
    expect_bad("fewer particle lines than the count", with_line(N, 2, "particles 4"),
               SUP_GEOMETRY_EPARSE, 6, "'bonds' after 3 particle lines", 0);
    expect_bad("more particle lines than the count", with_line(N, 2, "particles 2"),
               SUP_GEOMETRY_EPARSE, 5, "more particle lines than the 2 of line 2", 0);
    expect_bad("fewer bond lines", with_line(N, 6, "bonds 3"), SUP_GEOMETRY_EPARSE, 8,
               "1 of the 3 bonds", 0);
    expect_bad("more bond lines", with_line(N, 6, "bonds 1"), SUP_GEOMETRY_EPARSE, 8,
               "unexpected text after the last bond", 0);
    expect_bad("count 1e12", with_line(N, 2, "particles 1e12"), SUP_GEOMETRY_EPARSE, 2,
               "non-negative integer, got '1e12'", 0);
    expect_bad("count 10^12", with_line(N, 2, "particles 1000000000000"), SUP_GEOMETRY_EPARSE,
               2, "too large", 0);
    expect_bad("count INT_MAX, few lines", with_line(N, 6, "bonds 2147483647"),
               SUP_GEOMETRY_EPARSE, 8, "2147483645 of the 2147483647 bonds", 0);
    expect_bad("negative count", with_line(N, 2, "particles -3"), SUP_GEOMETRY_EPARSE, 2,
               "non-negative", 0);
    expect_bad("count missing", with_line(N, 2, "particles"), SUP_GEOMETRY_EPARSE, 2,
               "particles N", 0);
    expect_bad_lit("NUL in a number", "coaldiff-geometry 1\nparticles 3\n0 0 0.5\n1 0\0 0.5\n",
                 SUP_GEOMETRY_EPARSE, 4, "NUL byte", 0);
    expect_bad_lit("NUL in a comment", "coaldiff-geometry 1\n# a\0b\nparticles 0\nbonds 0\n",
                 SUP_GEOMETRY_EPARSE, 2, "NUL byte", 0);
    expect_bad_lit("NUL at the end", "coaldiff-geometry 1\nparticles 0\nbonds 0\n\0",
                 SUP_GEOMETRY_EPARSE, 4, "NUL byte", 0);

    /* very long lines */
    n = (size_t)snprintf(big, sizeof big, "coaldiff-geometry 1\nparticles 1\n");
    memset(big + n, '1', 150000);
    snprintf(big + n + 150000, sizeof big - n - 150000, " 0 1\nbonds 0\n");
    expect_bad("150000-digit number", big, SUP_GEOMETRY_EPARSE, 3, "x must be", 0);
    n = (size_t)snprintf(big, sizeof big, "coaldiff-geometry 1\nparticles 1\n");
    for (; n + 2 < 150000; n += 2) memcpy(big + n, "1 ", 2);
    snprintf(big + n, sizeof big - n, "\nbonds 0\n");
    expect_bad("75000 words", big, SUP_GEOMETRY_EPARSE, 3, "more than 8 words", 0);
    n = (size_t)snprintf(big, sizeof big, "coaldiff-geometry 1\n#");
    memset(big + n, 'c', 150000);
    snprintf(big + n + 150000, sizeof big - n - 150000, "\nparticles 1\n0 0 1\nbonds 0\n");
    {
        sup_geometry_out o;
        sup_geometry_error e;
        CHECK(read_text(big, &o, &e) == 0 && o.np == 1, "a 150000-character comment: %s",
              e.msg);
    }
    /* binary bytes in a word are shown as '?' */
    expect_bad("binary word", "\x7f\xff\x01garbage\n", SUP_GEOMETRY_EPARSE, 1, "'???garbage'",
               0);
}

static void test_malformed_gengeo(void)
{
    const char *G = GENGEO;
    expect_bad("gengeo version", with_line(G, 1, "LSMGeometry 1.3"), SUP_GEOMETRY_EUNSUPPORTED,
               1, "version '1.3'", 0);
    expect_bad("gengeo header", with_line(G, 1, "LSMGeometry"), SUP_GEOMETRY_EPARSE, 1, "header",
               0);
    expect_bad("bounding box NaN", with_line(G, 2, "BoundingBox 0 0 0 nan 5 0"),
               SUP_GEOMETRY_EPARSE, 2, "BoundingBox value", 0);
    expect_bad("bounding box short", with_line(G, 2, "BoundingBox 0 0 0 5 5"),
               SUP_GEOMETRY_EPARSE, 2, "6 numbers", 0);
    expect_bad("missing bounding box", with_line(G, 2, ""), SUP_GEOMETRY_EPARSE, 3,
               "BoundingBox", 0);
    expect_bad("periodic flag", with_line(G, 3, "PeriodicBoundaries 0 2 0"),
               SUP_GEOMETRY_EPARSE, 3, "0 or 1", 0);
    expect_bad("3D", with_line(G, 4, "Dimension 3D"), SUP_GEOMETRY_EUNSUPPORTED, 4, "3D", 0);
    expect_bad("dimension 4D", with_line(G, 4, "Dimension 4D"), SUP_GEOMETRY_EPARSE, 4,
               "Dimension", 0);
    expect_bad("missing BeginParticles", with_line(G, 5, ""), SUP_GEOMETRY_EPARSE, 6,
               "BeginParticles", 0);
    expect_bad("other particle type", with_line(G, 6, "RotSphere"), SUP_GEOMETRY_EUNSUPPORTED, 6,
               "'RotSphere' is not supported", 0);
    expect_bad("missing Simple", with_line(G, 6, ""), SUP_GEOMETRY_EPARSE, 7, "Simple", 0);
    expect_bad("z not 0", with_line(G, 9, "2 1 0.5 0.25 4 1"), SUP_GEOMETRY_EPARSE, 9,
               "z must be 0 in a 2D geometry, got '0.5'", 0);
    expect_bad("gengeo NaN radius", with_line(G, 8, "1 1 0 NaN 10 1"), SUP_GEOMETRY_EPARSE, 8,
               "radius", 0);
    expect_bad("gengeo negative radius", with_line(G, 10, "3 1 0 -0.5 7 2"),
               SUP_GEOMETRY_EPARSE, 10, "radius must be > 0, got '-0.5'", 0);
    expect_bad("gengeo id float", with_line(G, 8, "1 1 0 0.5 10.0 1"), SUP_GEOMETRY_EPARSE, 8,
               "particle id must be an integer", 0);
    expect_bad("gengeo id out of int", with_line(G, 8, "1 1 0 0.5 3000000000 1"),
               SUP_GEOMETRY_EPARSE, 8, "particle id must be in", 0);
    expect_bad("gengeo short particle line", with_line(G, 9, "2 1 0 0.25 4"),
               SUP_GEOMETRY_EPARSE, 9, "x y z radius id tag", 0);
    expect_bad("duplicate particle id", with_line(G, 10, "3 1 0 0.5 10 2"),
               SUP_GEOMETRY_EPARSE, 10, "particle id 10 is used twice (also on line 8)", 1);
    expect_bad("count 1e12", with_line(G, 7, "1e12"), SUP_GEOMETRY_EPARSE, 7, "'1e12'", 0);
    expect_bad("count 10^12", with_line(G, 7, "1000000000000"), SUP_GEOMETRY_EPARSE, 7,
               "too large", 0);
    expect_bad("count with more words", with_line(G, 7, "3 4"), SUP_GEOMETRY_EPARSE, 7,
               "alone", 0);
    expect_bad("particle count too large", with_line(G, 7, "4"), SUP_GEOMETRY_EPARSE, 11,
               "'EndParticles' after 3 particle lines, but line 7 says 4", 0);
    expect_bad("particle count too small", with_line(G, 7, "2"), SUP_GEOMETRY_EPARSE, 10,
               "more particle lines than the 2 of line 7", 0);
    expect_bad("huge particle count", with_line(G, 7, "2147483647"), SUP_GEOMETRY_EPARSE, 11,
               "'EndParticles' after 3", 0);
    expect_bad("missing EndParticles", with_line(G, 11, ""), SUP_GEOMETRY_EPARSE, 12,
               "expected 'EndParticles', got 'BeginConnect'", 0);
    expect_bad("truncated in particles", first_lines(G, 9), SUP_GEOMETRY_EPARSE, 9,
               "1 of the 3 particles", 0);
    expect_bad("truncated after EndParticles", first_lines(G, 11), SUP_GEOMETRY_EPARSE, 11,
               "BeginConnect", 0);
    expect_bad("truncated in bonds", first_lines(G, 14), SUP_GEOMETRY_EPARSE, 14,
               "1 of the 2 bonds", 0);
    expect_bad("missing EndConnect", first_lines(G, 15), SUP_GEOMETRY_EPARSE, 15, "EndConnect",
               0);
    expect_bad("bond count too large", with_line(G, 13, "3"), SUP_GEOMETRY_EPARSE, 16,
               "'EndConnect' after 2 bond lines, but line 13 says 3", 0);
    expect_bad("bond count too small", with_line(G, 13, "1"), SUP_GEOMETRY_EPARSE, 15,
               "expected 'EndConnect'", 0);
    expect_bad("unknown bond id", with_line(G, 15, "4 5 3"), SUP_GEOMETRY_EPARSE, 15,
               "particle id 5 is not in the particle list", 1);
    expect_bad("gengeo self bond", with_line(G, 15, "7 7 3"), SUP_GEOMETRY_EPARSE, 15,
               "itself", 0);
    expect_bad("gengeo duplicate bond", with_line(G, 15, "4 10 3"), SUP_GEOMETRY_EPARSE, 15,
               "duplicate bond: the same two particles as on line 14", 1);
    expect_bad("gengeo bond tag missing", with_line(G, 15, "4 7"), SUP_GEOMETRY_EPARSE, 15,
               "id1 id2 tag", 0);
    {
        char text[1024];
        snprintf(text, sizeof text, "%sjunk\n", G);
        expect_bad("junk after EndConnect", text, SUP_GEOMETRY_EPARSE, 17, "after EndConnect", 0);
    }
    expect_bad_n("gengeo truncated in the header", G, 40, SUP_GEOMETRY_EPARSE, 2, "BoundingBox", 0);
    {
        char text[1024];
        size_t n = strlen(G);
        memcpy(text, G, n + 1);
        text[strstr(G, "2 1 0") - G + 1] = '\0'; /* line 9 */
        expect_bad_n("gengeo NUL inside", text, n, SUP_GEOMETRY_EPARSE, 9, "NUL byte", 0);
    }
}

int main(void)
{
    find_datadir();
    RUN(test_native_basic);
    RUN(test_gengeo_basic);
    RUN(test_capacity);
    RUN(test_round_trip);
    RUN(test_real_gengeo);
    RUN(test_native_file);
    RUN(test_malformed_native);
    RUN(test_malformed_gengeo);
    return check_summary();
}
