/* progress.h - wall-clock timer and a progress line on stderr.
 *
 * Part of the coaldiff example support code. C99 and C++11.
 *
 * REQUIRES POSIX (clock_gettime, isatty, fileno): the including .c file
 * must start with
 *     #define _POSIX_C_SOURCE 200809L
 * before ANY #include (in C++ with glibc this is already implied).
 *
 *   double sup_now(void)                             monotonic time, seconds
 *   void sup_progress_start(p, label, total)         start timing
 *   void sup_progress_update(p, done)                report done of total
 *   void sup_progress_end(p)                         final line with elapsed time
 *
 * On a terminal the line "label: 42% (eta 3.1 s)" is redrawn in place
 * with '\r', at most 4 times a second. When stderr is not a terminal
 * (log file, pipe) a plain line is written at 25%, 50% and 75%, and
 * also after the first 2 s and then at least every 30 s, so that a long
 * run shows its ETA early; then the final "label: done in 3.2 s".
 * Calling update often is cheap (one clock read).
 *
 * Names ending in '_' are internal.
 */
#ifndef SUP_PROGRESS_H
#define SUP_PROGRESS_H

#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#if defined(__GLIBC__) && !defined(_POSIX_C_SOURCE)
#error "progress.h needs POSIX: put #define _POSIX_C_SOURCE 200809L before the first #include"
#endif

/* ---------------------------------------------------------------- types */

typedef struct {
    const char *label;  /* not copied: must outlive the progress */
    double total;       /* amount of work (any unit), > 0 */
    double start;       /* sup_now() at sup_progress_start */
    double last;        /* sup_now() at the last printed line */
    int tty;            /* stderr is a terminal */
    int quarter;        /* non-terminal: last quarter printed (0..3) */
    int width;          /* terminal: length of the last line printed */
    int lines;          /* non-terminal: lines printed so far */
} sup_progress;

/* ----------------------------------------------------------- functions */

/* Seconds from an arbitrary fixed origin, monotonic (not wall time). */
static inline double sup_now(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) return 0.0;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline void sup_progress_start(sup_progress *p, const char *label,
                                      double total)
{
    p->label = label ? label : "progress";
    p->total = total;
    p->start = sup_now();
    p->last = p->start;
    p->tty = isatty(fileno(stderr)) ? 1 : 0;
    p->quarter = 0;
    p->width = 0;
    p->lines = 0;
}

/* "3.1 s", "4.5 min", "2.0 h" */
static inline void sup_progress_time_(char *buf, size_t cap, double s)
{
    if (!(s >= 0.0)) snprintf(buf, cap, "?");
    else if (s < 99.5) snprintf(buf, cap, "%.1f s", s);
    else if (s < 5940.0) snprintf(buf, cap, "%.1f min", s / 60.0);
    else snprintf(buf, cap, "%.1f h", s / 3600.0);
}

/* Report that done (of total) has been completed. */
static inline void sup_progress_update(sup_progress *p, double done)
{
    double now, f, el;
    char eta[32];
    int pct, q;
    f = p->total > 0.0 ? done / p->total : 0.0;
    if (!(f > 0.0)) f = 0.0;
    if (f > 1.0) f = 1.0;
    now = sup_now();
    q = (int)(f * 4.0);
    if (p->tty && now - p->last < 0.25) return;
    if (!p->tty) { /* a new quarter (100% is sup_progress_end's), or time passing */
        int quarter = q > p->quarter && q <= 3;
        if (!quarter && now - p->last < (p->lines ? 30.0 : 2.0)) return;
        if (quarter) p->quarter = q;
    }
    el = now - p->start;
    if (f > 0.0) sup_progress_time_(eta, sizeof eta, el * (1.0 - f) / f);
    else snprintf(eta, sizeof eta, "?");
    pct = (int)(100.0 * f);
    if (p->tty) {
        char line[256];
        int n = snprintf(line, sizeof line, "%s: %3d%% (eta %s)", p->label, pct, eta);
        if (n < 0) return;
        if (n >= (int)sizeof line) n = (int)sizeof line - 1;
        /* pad with blanks to wipe the rest of a longer previous line */
        fprintf(stderr, "\r%s%*s", line, p->width > n ? p->width - n : 0, "");
        fflush(stderr);
        p->width = n;
    } else {
        fprintf(stderr, "%s: %d%% (eta %s)\n", p->label, pct, eta);
        p->lines++;
    }
    p->last = now;
}

/* Finish: prints "label: done in 3.2 s" (replacing the '\r' line). */
static inline void sup_progress_end(sup_progress *p)
{
    char el[32], line[256];
    int n;
    sup_progress_time_(el, sizeof el, sup_now() - p->start);
    n = snprintf(line, sizeof line, "%s: done in %s", p->label, el);
    if (n < 0) return;
    if (n >= (int)sizeof line) n = (int)sizeof line - 1;
    if (p->tty)
        fprintf(stderr, "\r%s%*s\n", line, p->width > n ? p->width - n : 0, "");
    else
        fprintf(stderr, "%s\n", line);
    fflush(stderr);
    p->width = 0;
}

#endif /* SUP_PROGRESS_H */
