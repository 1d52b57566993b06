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

#endif /* SUP_FS_H */
