/* liggghts_ours.c - coaldiff's side of bench/peers/liggghts_sheet.sh: the
   plane-sheet case of examples/sheet.c on one sample (top row held at 0.5,
   bottom row at 0.2, interior at 0.6, every touching pair linked with
   conductance D_p, explicit Euler at the stability limit), timed, and the
   same sample written as a LIGGGHTS data file. Built by the script with
       cc -std=c99 -O2 -I. -o liggghts_ours bench/peers/liggghts_ours.c -lm
   Usage:
       liggghts_ours ROWS COLS PERIODIC DP REPEATS DATA_OUT FIELD_OUT [STEPS]
   ROWS x COLS hexagonal sample of radius-1 disks (dem_hex_build; PERIODIC 1:
   periodic x, 0: the paper's sealed sides), D_p = DP. First one untimed run
   finds the half time; then REPEATS timed runs of STEPS steps (default: the
   step at which the fractional loss first reaches 1/2, so that the timed runs
   are exactly the steps needed for D_m) from the same initial state, each
   repeated (re-initialised) until it has taken 0.2 s; the O(N) reset is
   inside the timing (below 1/1000 of a pass). Writes
     DATA_OUT   the sample for LIGGGHTS' read_data (atom_style granular:
                id type diameter density x y z; type 1 free, 2 bottom row,
                3 top row), diameter 2 (1 + OVERLAP/2) from the environment
                variable LIGGGHTS_OVERLAP (default 1e-6): every touching pair
                then overlaps by OVERLAP (in units of r = 1)
     FIELD_OUT  "id c" after STEPS steps, %.17g, ids as in DATA_OUT
   Prints a line "ours_seconds: T1 T2 ..." (the time per pass of each repeat)
   and one line of key=value pairs for the script:
     ours: n= links= dt= steps= steps_half= tau= (tau_1/2, cd_sheet_half_tau)
           t_half= dm_cells= dm_centre= sum_free0= sum_free_inf=
           seconds= (median of the repeats) best=
   dm_* are D_m / D_p with l = rows sqrt(3) (l_cells) and (rows - 1) sqrt(3)
   (l_centre), D_m = tau_1/2 l^2 / t_1/2 as examples/sheet.c computes it. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BENCH_UTIL_IMPLEMENTATION
#include "../bench_util.h"
#include "coaldiff.h"
#include "dem.h"

#define SQRT3 1.7320508075688772

static const double C0 = 0.6, C1 = 0.5, C2 = 0.2;

static void die(const char *what) {
    fprintf(stderr, "liggghts_ours: %s\n", what);
    exit(1);
}

int main(int argc, char **argv) {
    dem_hex h = dem_default_hex();
    int np, nl, i, rep, repeats, st;
    long k, steps_half = 0, steps;
    double *x, *y, *c, *secs, dp, dt, m_inf = 0, sum0 = 0, sum_inf = 0, t_half = 0;
    double y_bottom, y_top, overlap, tau = cd_sheet_half_tau();
    int *row, *li, *lj;
    unsigned char *role;
    const char *env;
    FILE *f;
    cd_system s = cd_default_system();

    if (argc < 8) die("usage: liggghts_ours ROWS COLS PERIODIC DP REPEATS DATA_OUT FIELD_OUT [STEPS]");
    memset(&h, 0, sizeof h);
    h.rows = atoi(argv[1]);
    h.cols = atoi(argv[2]);
    h.periodic_x = atoi(argv[3]);
    h.radius = 1.0;
    dp = atof(argv[4]);
    repeats = atoi(argv[5]);
    if (repeats < 1) repeats = 1;
    env = getenv("LIGGGHTS_OVERLAP");
    overlap = env && *env ? atof(env) : 1e-6;
    if ((st = dem_hex_counts(&h, &np, &nl)) != DEM_OK) die(dem_status_message(st));
    x = malloc(sizeof(double) * (size_t)np);
    y = malloc(sizeof(double) * (size_t)np);
    c = malloc(sizeof(double) * (size_t)np);
    row = malloc(sizeof(int) * (size_t)np);
    role = malloc((size_t)np);
    li = malloc(sizeof(int) * (size_t)nl);
    lj = malloc(sizeof(int) * (size_t)nl);
    secs = malloc(sizeof(double) * (size_t)repeats);
    if (!x || !y || !c || !row || !role || !li || !lj || !secs) die("out of memory");
    if ((st = dem_hex_build(&h, x, y, row, np, li, lj, nl)) != DEM_OK) die(dem_status_message(st));
    y_bottom = 1.0;
    y_top = 1.0 + (h.rows - 1) * SQRT3;
    for (i = 0; i < np; ++i) {
        int top = row[i] == h.rows - 1, bottom = row[i] == 0;
        role[i] = top || bottom ? CD_FIXED : CD_FREE;
        if (role[i] == CD_FREE) {
            /* the steady state is linear in y between the centres of the fixed rows */
            double steady = C2 + (C1 - C2) * (y[i] - y_bottom) / (y_top - y_bottom);
            m_inf += dem_hex_cell_area(1.0) * (C0 - steady);
            sum0 += C0;
            sum_inf += steady;
        }
    }
    s.p.n = np; s.p.c = c; s.p.measure = NULL; s.p.measure_all = dem_hex_cell_area(1.0);
    s.p.role = role;
    s.l.n = nl; s.l.i = li; s.l.j = lj; s.l.g = NULL; s.l.g_all = dp;
    s.work_bytes = cd_work_bytes(&s, CD_EULER);
    if (!(s.work = malloc(s.work_bytes))) die("out of memory");
    if ((st = cd_prepare(&s)) != CD_OK) die(cd_status_message(st));
    dt = s.dt_max;

    /* the measuring run: until the fractional loss reaches 1/2 */
    for (i = 0; i < np; ++i) c[i] = row[i] == h.rows - 1 ? C1 : row[i] == 0 ? C2 : C0;
    s.released = 0;
    {
        double loss_prev = 0, loss;
        for (k = 1; k < 100000000L; ++k) {
            if ((st = cd_step(&s, CD_EULER, dt)) != CD_OK) die(cd_status_message(st));
            loss = s.released / m_inf;
            if (loss >= 0.5) {
                t_half = (double)(k - 1) * dt + (0.5 - loss_prev) / (loss - loss_prev) * dt;
                steps_half = k;
                break;
            }
            loss_prev = loss;
        }
    }
    if (steps_half == 0) die("no half time");
    steps = argc > 8 ? atol(argv[8]) : steps_half;

    /* the timed runs: the same steps from the same state, the fractional loss
       read after every step as the measuring run does (one division) */
    for (rep = 0; rep < repeats; ++rep) {
        /* a repeat is as many passes of STEPS steps as fill 0.2 s (a few ms
           are too short to time on a shared machine); its time per pass */
        double t0 = bu_now(), t1, sink = 0;
        long passes = 0;
        do {
            for (i = 0; i < np; ++i) c[i] = row[i] == h.rows - 1 ? C1 : row[i] == 0 ? C2 : C0;
            s.released = 0;
            for (k = 0; k < steps; ++k) {
                cd_step(&s, CD_EULER, dt);
                sink += s.released / m_inf;
            }
            ++passes;
            t1 = bu_now();
        } while (t1 - t0 < 0.2);
        secs[rep] = (t1 - t0) / (double)passes;
        if (sink < 0) printf("#\n"); /* keeps the loss reads */
    }

    /* LIGGGHTS' sample: the same centres, diameter 2 (1 + overlap/2), z = 0 */
    if (!(f = fopen(argv[6], "w"))) die("cannot write the data file");
    fprintf(f, "LIGGGHTS data: coaldiff sheet sample %d rows x %d cols, %s sides, overlap %.3g\n\n",
            h.rows, h.cols, h.periodic_x ? "periodic" : "sealed", overlap);
    fprintf(f, "%d atoms\n3 atom types\n\n", np);
    if (h.periodic_x)
        fprintf(f, "0 %.17g xlo xhi\n", dem_hex_width(&h));
    else
        fprintf(f, "%.17g %.17g xlo xhi\n", -2.0, dem_hex_width(&h) + 2.0);
    fprintf(f, "%.17g %.17g ylo yhi\n-2 2 zlo zhi\n\nAtoms\n\n", -2.0, y_top + 3.0);
    for (i = 0; i < np; ++i)
        fprintf(f, "%d %d %.17g 1 %.17g %.17g 0\n", i + 1, row[i] == 0 ? 2 : row[i] == h.rows - 1 ? 3 : 1,
                2.0 * (1.0 + 0.5 * overlap), x[i], y[i]);
    if (fclose(f)) die("cannot write the data file");
    if (!(f = fopen(argv[7], "w"))) die("cannot write the field file");
    for (i = 0; i < np; ++i) fprintf(f, "%d %.17g\n", i + 1, c[i]);
    if (fclose(f)) die("cannot write the field file");

    {
        double l_cells = h.rows * SQRT3, l_centre = (h.rows - 1) * SQRT3;
        bu_stats t = bu_summary(secs, repeats);
        printf("ours_seconds:");
        for (rep = 0; rep < repeats; ++rep) printf(" %.6g", secs[rep]);
        printf("\n");
        printf("ours: n=%d links=%d dt=%.17g steps=%ld steps_half=%ld tau=%.17g t_half=%.17g dm_cells=%.17g "
               "dm_centre=%.17g sum_free0=%.17g sum_free_inf=%.17g seconds=%.6g best=%.6g\n",
               np, nl, dt, steps, steps_half, tau, t_half, tau * l_cells * l_cells / t_half / dp,
               tau * l_centre * l_centre / t_half / dp, sum0, sum_inf, t.median, t.min);
    }
    free(x); free(y); free(c); free(row); free(role); free(li); free(lj); free(s.work); free(secs);
    return 0;
}
