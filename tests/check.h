/* check.h - the tests' tiny framework (one test program = one translation unit).

     CHECK(cond, fmt, ...)            passes when cond is true; on failure prints
                                      file:line, the condition and the printf message
     CHECK_NEAR(a, b, tol, what)      |a - b| <= tol (NaN fails), prints both values
     CHECK_REL(a, b, rel, what)       |a - b| <= rel |b|
     RUN(group)                       calls static void group(void), prints its
                                      check and failure counts and its run time
     check_summary()                  prints, as the LAST line, "N passed, N failed",
                                      returns the exit code (0 iff nothing failed)

   Everything goes to stdout, flushed, so failures and the summary keep their order. */
#ifndef CHECK_H
#define CHECK_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <time.h>

static int check__passed, check__failed;


static inline int check__report(int ok, const char *file, int line, const char *cond,
                                const char *fmt, ...) {
    va_list ap;
    if (ok) {
        ++check__passed;
        return 1;
    }
    ++check__failed;
    printf("FAIL %s:%d: %s: ", file, line, cond);
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
    return 0;
}

/* the format is the first variadic argument, so CHECK(c, "text") is valid C99 */
#define CHECK(cond, ...) check__report(!!(cond), __FILE__, __LINE__, #cond, __VA_ARGS__)

static inline int check__near(double a, double b, double tol, const char *what, const char *file,
                              int line) {
    double d = fabs(a - b);
    return check__report(d <= tol, file, line, what, "%.17g vs %.17g, |diff| = %.3g > tol %.3g",
                         a, b, d, tol);
}
#define CHECK_NEAR(a, b, tol, what) check__near((a), (b), (tol), (what), __FILE__, __LINE__)
#define CHECK_REL(a, b, rel, what) check__near((a), (b), (rel) * fabs((double)(b)), (what), __FILE__, __LINE__)

static inline void check__run(void (*group)(void), const char *name) {
    int p0 = check__passed, f0 = check__failed;
    clock_t t0 = clock();
    group();
    printf("%-28s %6d checks, %d failed, %.2f s\n", name, check__passed - p0 + check__failed - f0,
           check__failed - f0, (double)(clock() - t0) / CLOCKS_PER_SEC);
    fflush(stdout);
}
#define RUN(group) check__run(group, #group)

static inline int check_summary(void) {
    printf("%d passed, %d failed\n", check__passed, check__failed);
    fflush(stdout);
    return check__failed ? 1 : 0;
}

#endif /* CHECK_H */
