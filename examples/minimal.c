/* minimal.c - coaldiff.h in a host code: a complete program, valid C99 and
   C++11 (CI builds it both ways and runs it). A 2D hexagonal sheet from
   dem.h (radius-1 disks, lengths in particle radii r), the top row held at
   1, the rest starting at 0, D_p = 6 (r^2 per time unit); prints the amount
   that entered through the top row and checks the budget. Every path frees
   what it allocated, and a failed write to stdout is an error. */
#include <stdio.h>
#include <stdlib.h>

#include "../coaldiff.h"
#include "../dem.h"

int main(void) {
    dem_hex h = dem_default_hex();
    int n = 0, m = 0, i, st = CD_OK, steps = 0;
    long where = -1;
    double *x = NULL, *y = NULL, *c = NULL;
    int *row = NULL, *li = NULL, *lj = NULL;
    unsigned char *role = NULL;
    cd_system s = cd_default_system();
    cd_stats before, after;

    h.rows = 20; h.cols = 10; h.radius = 1.0; h.periodic_x = 0;
    if (dem_hex_counts(&h, &n, &m) != DEM_OK) return 1;
    x = (double *)malloc(sizeof(double) * n); y = (double *)malloc(sizeof(double) * n);
    c = (double *)malloc(sizeof(double) * n);
    row = (int *)malloc(sizeof(int) * n); role = (unsigned char *)malloc(n);
    li = (int *)malloc(sizeof(int) * m); lj = (int *)malloc(sizeof(int) * m);
    if (!x || !y || !c || !row || !role || !li || !lj) st = CD_ERR_WORK_SIZE;
    else if (dem_hex_build(&h, x, y, row, n, li, lj, m) != DEM_OK) st = CD_ERR_INVALID_ARGUMENT;
    if (st == CD_OK) {
        for (i = 0; i < n; ++i) {
            role[i] = row[i] == h.rows - 1 ? CD_FIXED : CD_FREE;
            c[i] = row[i] == h.rows - 1 ? 1.0 : 0.0;
        }
        s.p.n = n; s.p.c = c; s.p.measure = NULL; s.p.measure_all = dem_hex_cell_area(h.radius);
        s.p.role = role;
        s.l.n = m; s.l.i = li; s.l.j = lj; s.l.g = NULL; s.l.g_all = 6.0; /* D_p */
        s.work_bytes = cd_work_bytes(&s, CD_EULER);
        s.work = malloc(s.work_bytes);
        st = s.work ? cd_check(&s, &where) : CD_ERR_WORK_SIZE;
    }
    if (st == CD_OK) st = cd_prepare(&s);
    if (st == CD_OK) st = cd_get_stats(&s, &before);
    for (steps = 0; st == CD_OK && steps < 1000; ++steps) st = cd_step(&s, CD_EULER, s.dt_max);
    if (st == CD_OK) st = cd_get_stats(&s, &after);
    if (st != CD_OK) fprintf(stderr, "minimal: %s (item %ld)\n", cd_status_message(st), where);
    else printf("minimal: %d particles, %d links, dt_max = %.6f, %d steps: %.6f entered through the top row; "
                "held + released - initial = %.1e\n",
                n, m, s.dt_max, steps, -after.released, after.total - before.total);
    free(x); free(y); free(c); free(s.work); free(row); free(role); free(li); free(lj);
    if (st == CD_OK && (fflush(stdout) != 0 || ferror(stdout))) {
        fprintf(stderr, "minimal: cannot write to standard output\n");
        return 1;
    }
    return st == CD_OK ? 0 : 1;
}
