// SPDX-License-Identifier: MIT
#define _XOPEN_SOURCE 700 // nftw
#include "dctcal/fsutil.h"

#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

dct_status dct_mkdirs(const char *path)
{
    return dct_mkdirs_noting(path, NULL, 0);
}

dct_status dct_mkdirs_noting(const char *path, char *created, size_t created_size)
{
    if (created && created_size) {
        created[0] = '\0';
    }
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf) {
        return DCT_ERR_IO;
    }
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; ++i) {
        if (buf[i] == '/' || buf[i] == '\0') {
            char saved = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0777) == 0) {
                if (created && created_size && !created[0]) {
                    snprintf(created, created_size, "%s", buf);
                }
            } else if (errno != EEXIST) {
                return DCT_ERR_IO;
            }
            buf[i] = saved;
        }
    }
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode) ? DCT_OK : DCT_ERR_IO;
}

int dct_create_exclusive(char *path, size_t suffix_len)
{
    static _Atomic uint64_t counter;
    static const char digits[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    size_t n = strlen(path);
    if (suffix_len > n || suffix_len > 16) {
        errno = EINVAL;
        return -1;
    }
    for (int attempt = 0; attempt < 100; ++attempt) {
        // Unique within this process (counter), across processes (pid) and runs (clock).
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        uint64_t v = atomic_fetch_add(&counter, 1) * 0x9E3779B97F4A7C15u ^ (uint64_t)getpid() << 32 ^
                     (uint64_t)ts.tv_nsec ^ (uint64_t)ts.tv_sec * 0xBF58476D1CE4E5B9u;
        for (size_t i = 0; i < suffix_len; ++i) {
            path[n - suffix_len + i] = digits[v % 62];
            v /= 62;
        }
        // 0666 and the umask, as any program's new file: no fixed mode that overrides the
        // user's umask (mkstemp's 0600 would make outputs private, a chmod 0644 public).
        int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST) {
            return fd;
        }
    }
    errno = EEXIST;
    return -1;
}

dct_status dct_atomic_open(dct_atomic_file *f, const char *path)
{
    memset(f, 0, sizeof *f);
    if (!path || !path[0] || strlen(path) + 16 >= sizeof f->path) {
        return DCT_ERR_IO;
    }
    strcpy(f->path, path);
    snprintf(f->temp_path, sizeof f->temp_path, "%s.tmpXXXXXX", path);
    int fd = dct_create_exclusive(f->temp_path, 6);
    if (fd < 0) {
        f->temp_path[0] = '\0';
        return DCT_ERR_IO;
    }
    f->fp = fdopen(fd, "w");
    if (!f->fp) {
        close(fd);
        unlink(f->temp_path);
        f->temp_path[0] = '\0';
        return DCT_ERR_IO;
    }
    return DCT_OK;
}

dct_status dct_atomic_commit(dct_atomic_file *f)
{
    if (!f->fp) {
        return DCT_ERR_IO;
    }
    // errno of the first failure is kept for the caller's message (ENOSPC on a full disk; a
    // write that failed earlier left it, ferror only says that one did).
    int saved = 0;
    int bad = ferror(f->fp) || fflush(f->fp) != 0 || fsync(fileno(f->fp)) != 0;
    if (bad) saved = errno ? errno : EIO;
    if (fclose(f->fp) != 0 && !bad) {
        bad = 1;
        saved = errno;
    }
    f->fp = NULL;
    if (!bad && rename(f->temp_path, f->path) != 0) {
        bad = 1;
        saved = errno;
    }
    if (bad) {
        unlink(f->temp_path);
        f->temp_path[0] = '\0';
        errno = saved;
        return DCT_ERR_IO;
    }
    f->temp_path[0] = '\0';
    return DCT_OK;
}

void dct_atomic_abort(dct_atomic_file *f)
{
    if (f->fp) {
        fclose(f->fp);
        f->fp = NULL;
    }
    if (f->temp_path[0]) {
        unlink(f->temp_path);
        f->temp_path[0] = '\0';
    }
}

char *dct_path_join(char *out, size_t out_size, const char *dir, const char *name)
{
    size_t n = strlen(dir);
    int len = snprintf(out, out_size, "%s%s%s", dir, (n > 0 && dir[n - 1] == '/') ? "" : "/", name);
    if (len < 0 || (size_t)len >= out_size) {
        out[0] = '\0'; // a truncated path could name another file
    }
    return out;
}

bool dct_path_fits(const char *joined)
{
    return joined && joined[0];
}

static int remove_entry(const char *path, const struct stat *st, int type, struct FTW *ftw)
{
    (void)st;
    (void)type;
    (void)ftw;
    return remove(path) == 0 || errno == ENOENT ? 0 : -1;
}

dct_status dct_remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0) {
        return errno == ENOENT ? DCT_OK : DCT_ERR_IO;
    }
    return nftw(path, remove_entry, 16, FTW_DEPTH | FTW_PHYS) == 0 ? DCT_OK : DCT_ERR_IO;
}
