/* fs.h - output directories and files.
 *
 * Part of the coaldiff example support code. C99 and C++11.
 *
 * USES POSIX (mkdir, stat): the including .c file should start with
 *     #define _POSIX_C_SOURCE 200809L
 * before ANY #include (in C++ with glibc this is already implied).
 *
 *   int sup_mkdir_p(const char *path)
 *       create path and missing parents (like mkdir -p); existing
 *       directories are fine. 0, or -1 with errno set and a message
 *       "cannot create directory DIR: reason" on stderr.
 *   FILE *sup_open_out(const char *dir, const char *name, char *pathbuf,
 *                      size_t cap)
 *       open dir/name for writing (binary mode, truncating), creating
 *       the directories first. The joined path is left in pathbuf (if not
 *       NULL) for messages. On failure prints "cannot write PATH: reason"
 *       to stderr and returns NULL with errno set.
 *   int sup_close_out(FILE *f, const char *path)
 *       flush and close a file from sup_open_out: 0, or -1 after "cannot
 *       write PATH: reason" on stderr when the close or any earlier write
 *       failed (a full disk, an I/O error). Every output file ends here, so
 *       that no write error goes unreported.
 *   int sup_check_stdout(const char *program)
 *       flush stdout: 0, or -1 after "PROGRAM: cannot write to standard
 *       output: reason" on stderr when this or an earlier write to it
 *       failed (e.g. redirected to a full disk). Call it before exiting 0.
 */
#ifndef SUP_FS_H
#define SUP_FS_H

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

static inline int sup_mkdir_p(const char *path)
{
    size_t n;
    char *buf, *p;
    if (!path || !*path) {
        fprintf(stderr, "cannot create directory '': %s\n", strerror(ENOENT));
        errno = ENOENT;
        return -1;
    }
    n = strlen(path);
    buf = (char *)malloc(n + 1);
    if (!buf) {
        fprintf(stderr, "cannot create directory %s: %s\n", path, strerror(ENOMEM));
        errno = ENOMEM;
        return -1;
    }
    memcpy(buf, path, n + 1);
    for (p = buf + 1;; p++) { /* buf + 1: never try to create "" for "/x" */
        if (*p == '/' || *p == '\0') {
            char c = *p;
            *p = '\0';
            if (p[-1] != '/' && mkdir(buf, 0777) != 0) { /* skip "a//b" */
                int e = errno;
                struct stat st;
                if (stat(buf, &st) != 0 || !S_ISDIR(st.st_mode)) {
                    if (e == EEXIST) e = ENOTDIR; /* a file is in the way */
                    fprintf(stderr, "cannot create directory %s: %s\n", buf,
                            strerror(e));
                    free(buf);
                    errno = e;
                    return -1;
                }
            }
            *p = c;
            if (c == '\0') break;
        }
    }
    free(buf);
    return 0;
}

static inline FILE *sup_open_out(const char *dir, const char *name,
                                 char *pathbuf, size_t cap)
{
    char local[4096], *buf, *slash;
    size_t bcap, dl;
    int n;
    FILE *f;
    if (pathbuf && cap > 0) {
        buf = pathbuf;
        bcap = cap;
    } else {
        buf = local;
        bcap = sizeof local;
    }
    if (!name || !*name) {
        fprintf(stderr, "cannot write %s/(no name): %s\n", dir ? dir : ".",
                strerror(EINVAL));
        buf[0] = '\0';
        errno = EINVAL;
        return NULL;
    }
    dl = dir ? strlen(dir) : 0;
    if (dl > 0)
        n = snprintf(buf, bcap, "%s%s%s", dir, dir[dl - 1] == '/' ? "" : "/", name);
    else
        n = snprintf(buf, bcap, "%s", name);
    if (n < 0 || (size_t)n >= bcap) {
        fprintf(stderr, "cannot write %s/%s: %s\n", dl ? dir : ".", name,
                strerror(ENAMETOOLONG));
        errno = ENAMETOOLONG;
        return NULL;
    }
    slash = strrchr(buf, '/'); /* create the directory part (dir and any in name) */
    if (slash && slash != buf) {
        int rc;
        *slash = '\0';
        rc = sup_mkdir_p(buf);
        *slash = '/';
        if (rc != 0) return NULL;
    }
    f = fopen(buf, "wb");
    if (!f) {
        int e = errno;
        fprintf(stderr, "cannot write %s: %s\n", buf, strerror(e));
        errno = e;
    }
    return f;
}

/* The reason for a failed stream: errno of the failing call; none when an
 * earlier buffered write failed and stdio kept only its error flag. */
static inline const char *sup_write_error_(int e)
{
    return e ? strerror(e) : "an earlier write failed (disk full or I/O error)";
}

static inline int sup_close_out(FILE *f, const char *path)
{
    int bad, e;
    if (!f) return -1;
    errno = 0;
    bad = fflush(f) != 0;
    e = errno;
    bad |= ferror(f) != 0;
    errno = 0;
    if (fclose(f) != 0) {
        bad = 1;
        if (!e) e = errno;
    }
    if (bad) fprintf(stderr, "cannot write %s: %s\n", path ? path : "(file)", sup_write_error_(e));
    return bad ? -1 : 0;
}

static inline int sup_check_stdout(const char *program)
{
    int bad, e;
    errno = 0;
    bad = fflush(stdout) != 0;
    e = errno;
    if (!bad && !ferror(stdout)) return 0;
    fprintf(stderr, "%s: cannot write to standard output: %s\n", program ? program : "program",
            sup_write_error_(e));
    return -1;
}

#endif /* SUP_FS_H */
