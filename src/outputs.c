// SPDX-License-Identifier: MIT
/// Result files staged in a private folder and committed together (dctcal/outputs.h).
#define _DEFAULT_SOURCE // flock
#include "dctcal/outputs.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dctcal/fsutil.h"

#define STAGING_TAG ".dctcal-staging."
#define MARKER ".committing"

/// One run's outputs at a time; the mutex keeps the interrupt watcher out of a commit.
static pthread_mutex_t outputs_mutex = PTHREAD_MUTEX_INITIALIZER;
static dct_outputs *active = NULL;

/// snprintf for paths: false (and an empty string) when the path does not fit.
static bool path_printf(char *out, size_t size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(out, size, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= size) {
        out[0] = '\0';
        return false;
    }
    return true;
}

static bool is_dir(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static bool exists(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0;
}

/// Splits dir into its parent ("." if none) and its last name.
static void split_dir(const char *dir, char *parent, size_t parent_size, const char **base)
{
    const char *slash = strrchr(dir, '/');
    if (!slash) {
        snprintf(parent, parent_size, ".");
        *base = dir;
    } else if (slash == dir) {
        snprintf(parent, parent_size, "/");
        *base = slash + 1;
    } else {
        snprintf(parent, parent_size, "%.*s", (int)(slash - dir), dir);
        *base = slash + 1;
    }
}

static void sync_path(const char *path)
{
    int fd = open(path, O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

/// Renames staged entry `name` into dir. A folder entry (blindtest's cases/) replaces the
/// old folder of that name, which goes into the staging folder to be removed with it.
static bool move_into(const char *stage, const char *dir, const char *name)
{
    char from[8192], to[8192];
    path_printf(from, sizeof from, "%s/%s", stage, name);
    path_printf(to, sizeof to, "%s/%s", dir, name);
    if (!exists(from)) {
        return true; // moved before the crash this run recovers from
    }
    if (is_dir(from) && is_dir(to)) {
        char old[8192];
        path_printf(old, sizeof old, "%s/.old.%s", stage, name);
        if (rename(to, old) != 0) {
            return false;
        }
    }
    return rename(from, to) == 0;
}

/// Steps 2 and 3 of the commit, also run to roll a killed commit forward.
static bool finish_commit(const char *stage, const char *dir)
{
    if (!is_dir(dir) && mkdir(dir, 0777) != 0 && errno != EEXIST) {
        return false;
    }
    DIR *d = opendir(stage);
    if (!d) {
        return false;
    }
    bool ok = true;
    for (struct dirent *e = readdir(d); e; e = readdir(d)) {
        if (e->d_name[0] != '.') {
            ok = move_into(stage, dir, e->d_name) && ok;
        }
    }
    closedir(d);
    sync_path(dir);
    if (ok) {
        dct_remove_tree(stage);
    }
    return ok;
}

/// A staging folder whose run is gone: finish its commit or delete it. A live run holds
/// the flock of its folder and is left alone. A journalled set that cannot be moved now is
/// kept for a later run rather than lost.
static void recover_one(const char *stage, const char *dir)
{
    int fd = open(stage, O_RDONLY | O_DIRECTORY);
    if (fd < 0) {
        return;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) == 0) {
        char marker[8192];
        path_printf(marker, sizeof marker, "%s/%s", stage, MARKER);
        if (!exists(marker)) {
            dct_remove_tree(stage);
        } else {
            finish_commit(stage, dir);
        }
    }
    close(fd);
}

/// Every staging folder for dir: inside dir and, for a dir that was new, beside it.
static void recover(const char *dir, const char *parent, const char *base)
{
    char prefix[4200];
    const char *where[2] = {dir, parent};
    for (int w = 0; w < 2; ++w) {
        if (w == 0) {
            path_printf(prefix, sizeof prefix, "%s", STAGING_TAG);
        } else {
            snprintf(prefix, sizeof prefix, ".%s%s", base, STAGING_TAG);
        }
        DIR *d = opendir(where[w]);
        if (!d) {
            continue;
        }
        for (struct dirent *e = readdir(d); e; e = readdir(d)) {
            if (strncmp(e->d_name, prefix, strlen(prefix)) == 0) {
                char stage[8192];
                path_printf(stage, sizeof stage, "%s/%s", where[w], e->d_name);
                recover_one(stage, dir);
            }
        }
        closedir(d);
    }
}

dct_status dct_outputs_begin(dct_outputs *o, const char *dir, char *err, size_t err_size)
{
    memset(o, 0, sizeof *o);
    o->lock_fd = -1;
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/') {
        --n;
    }
    if (n == 0 || n + 64 >= sizeof o->dir) {
        snprintf(err, err_size, "output folder '%s': expected a path of 1 to %zu characters", dir, sizeof o->dir - 64);
        return DCT_ERR_IO;
    }
    snprintf(o->dir, sizeof o->dir, "%.*s", (int)n, dir);
    char parent[4096];
    const char *base;
    split_dir(o->dir, parent, sizeof parent, &base);
    recover(o->dir, parent, base);
    if (exists(o->dir) && !is_dir(o->dir)) {
        snprintf(err, err_size, "output folder '%s' exists and is not a folder", o->dir);
        return DCT_ERR_IO;
    }
    if (is_dir(o->dir)) {
        path_printf(o->stage, sizeof o->stage, "%s/%sXXXXXX", o->dir, STAGING_TAG);
    } else if (dct_mkdirs_noting(parent, o->created, sizeof o->created) == DCT_OK) {
        path_printf(o->stage, sizeof o->stage, "%s/.%s%sXXXXXX", parent, base, STAGING_TAG);
    } else {
        snprintf(err, err_size, "cannot create output folder '%s'", o->dir);
        dct_outputs_abort(o);
        return DCT_ERR_IO;
    }
    if (!mkdtemp(o->stage)) {
        o->stage[0] = '\0';
    }
    if (!o->stage[0] || (o->lock_fd = open(o->stage, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) < 0 || flock(o->lock_fd, LOCK_EX) != 0) {
        snprintf(err, err_size, "cannot create a staging folder for '%s' (%s)", o->dir, strerror(errno));
        dct_outputs_abort(o);
        return DCT_ERR_IO;
    }
    pthread_mutex_lock(&outputs_mutex);
    o->active = true;
    active = o;
    pthread_mutex_unlock(&outputs_mutex);
    return DCT_OK;
}

char *dct_outputs_path(const dct_outputs *o, const char *name, char *out, size_t out_size)
{
    return dct_path_join(out, out_size, o->stage, name);
}

/// Syncs every staged file, then writes the marker: from now on the set is complete.
/// Refuses (before the marker) when a file would have to replace a folder or the reverse.
static bool write_marker(const char *stage, const char *dir, char *err, size_t err_size)
{
    DIR *d = opendir(stage);
    if (!d) {
        snprintf(err, err_size, "cannot read the staging folder '%s'", stage);
        return false;
    }
    char path[8192], target[8192];
    bool ok = true;
    for (struct dirent *e = readdir(d); e && ok; e = readdir(d)) {
        if (e->d_name[0] != '.') {
            path_printf(path, sizeof path, "%s/%s", stage, e->d_name);
            path_printf(target, sizeof target, "%s/%s", dir, e->d_name);
            if (exists(target) && is_dir(target) != is_dir(path)) {
                snprintf(err, err_size, "nothing written to '%s': '%s' is in the way (%s)", dir, target,
                         is_dir(target) ? "a folder where a file goes" : "a file where a folder goes");
                ok = false;
            }
            sync_path(path);
        }
    }
    closedir(d);
    if (!ok) {
        return false;
    }
    path_printf(path, sizeof path, "%s/%s", stage, MARKER);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ok = fd >= 0 && fsync(fd) == 0;
    if (fd >= 0) {
        close(fd);
    }
    sync_path(stage);
    if (!ok) {
        snprintf(err, err_size, "cannot write in the staging folder '%s' (%s)", stage, strerror(errno));
    }
    return ok;
}

/// Removes the staging folder and the folders created for it; call with the mutex held.
static void abort_locked(dct_outputs *o)
{
    if (!o->active && !o->stage[0] && !o->created[0]) {
        return; // never begun (a zeroed struct), or already finished
    }
    if (o->stage[0]) {
        dct_remove_tree(o->stage);
        o->stage[0] = '\0';
    }
    if (o->created[0]) {
        // The parents this run made, deepest first; rmdir stops at a folder in use.
        char p[4096];
        path_printf(p, sizeof p, "%s", o->dir);
        size_t keep = strlen(o->created);
        for (char *slash = strrchr(p, '/'); slash && strlen(p) > keep; slash = strrchr(p, '/')) {
            *slash = '\0';
            if (strlen(p) >= keep && rmdir(p) != 0) {
                break;
            }
        }
        o->created[0] = '\0';
    }
    if (o->lock_fd >= 0) {
        close(o->lock_fd);
        o->lock_fd = -1;
    }
    o->active = false;
    if (active == o) {
        active = NULL;
    }
}

dct_status dct_outputs_commit(dct_outputs *o, char *err, size_t err_size)
{
    pthread_mutex_lock(&outputs_mutex);
    if (!o->active) {
        pthread_mutex_unlock(&outputs_mutex);
        snprintf(err, err_size, "internal error: no staged outputs to commit");
        return DCT_ERR_IO;
    }
    bool ok = write_marker(o->stage, o->dir, err, err_size);
    if (ok && !finish_commit(o->stage, o->dir)) {
        // The set is complete and journalled: the next run into this folder finishes it.
        snprintf(err, err_size, "cannot move the result files into '%s' (%s); the next run into it finishes the move",
                 o->dir, strerror(errno));
        o->stage[0] = '\0';
        ok = false;
    }
    if (ok || !o->stage[0]) {
        o->stage[0] = '\0';
        o->created[0] = '\0';
    }
    abort_locked(o);
    pthread_mutex_unlock(&outputs_mutex);
    return ok ? DCT_OK : DCT_ERR_IO;
}

void dct_outputs_abort(dct_outputs *o)
{
    pthread_mutex_lock(&outputs_mutex);
    abort_locked(o);
    pthread_mutex_unlock(&outputs_mutex);
}

const char *dct_outputs_abandon_for_exit(void)
{
    pthread_mutex_lock(&outputs_mutex); // kept: the process exits
    if (!active) {
        return NULL;
    }
    dct_outputs *o = active;
    // Renamed first, so that files the main thread creates meanwhile fail rather than
    // land in the folder being removed.
    char dead[sizeof o->stage];
    if (path_printf(dead, sizeof dead, "%s.dead", o->stage) && rename(o->stage, dead) == 0) {
        memcpy(o->stage, dead, sizeof dead);
    }
    abort_locked(o);
    return o->dir;
}
