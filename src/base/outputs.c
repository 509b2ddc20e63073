// SPDX-License-Identifier: MIT
/// Result files staged in a private folder and committed together (dctcal/outputs.h).
#define _DEFAULT_SOURCE // flock
#include "dctcal/outputs.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/decimal.h"
#include "dctcal/fsutil.h"

#define STAGING_TAG ".dctcal-staging."
#define MARKER      ".committing"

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

/// A folder itself, not a symbolic link to one.
static bool is_real_dir(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0 && S_ISDIR(st.st_mode);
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
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

/// Renames staged entry `name` into dir. A folder entry (blindtest's cases/) replaces the
/// old folder of that name, which goes into the staging folder to be removed with it. A
/// symbolic link in DIR is replaced by the rename, never followed.
static bool move_into(const char *stage, const char *dir, const char *name)
{
    char from[8192], to[8192], old[8192];
    if (!path_printf(from, sizeof from, "%s/%s", stage, name) || !path_printf(to, sizeof to, "%s/%s", dir, name) ||
        !path_printf(old, sizeof old, "%s/.old.%s", stage, name)) {
        errno = ENAMETOOLONG;
        return false;
    }
    if (!exists(from)) {
        return true; // moved before the crash this run recovers from
    }
    if (is_real_dir(from) && is_real_dir(to) && rename(to, old) != 0) {
        return false;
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
/// kept for a later run rather than lost. A symbolic link named like a staging folder is
/// not ours: never entered.
static void recover_one(const char *stage, const char *dir)
{
    int fd = open(stage, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) {
        return;
    }
    char marker[8192];
    if (flock(fd, LOCK_EX | LOCK_NB) == 0 && path_printf(marker, sizeof marker, "%s/%s", stage, MARKER)) {
        if (!exists(marker)) {
            dct_remove_tree(stage);
        } else {
            finish_commit(stage, dir);
        }
    }
    close(fd);
}

/// Every staging folder for dir: inside dir and, for a dir that was new, beside it.
/// Call with the parent lock held.
static void recover(const char *dir, const char *parent, const char *base)
{
    char prefix[4200];
    const char *where[2] = {dir, parent};
    for (int w = 0; w < 2; ++w) {
        if (!(w == 0 ? path_printf(prefix, sizeof prefix, "%s", STAGING_TAG)
                     : path_printf(prefix, sizeof prefix, ".%s%s", base, STAGING_TAG))) {
            continue;
        }
        DIR *d = opendir(where[w]);
        if (!d) {
            continue;
        }
        for (struct dirent *e = readdir(d); e; e = readdir(d)) {
            char stage[8192];
            if (strncmp(e->d_name, prefix, strlen(prefix)) == 0 &&
                path_printf(stage, sizeof stage, "%s/%s", where[w], e->d_name)) {
                recover_one(stage, dir);
            }
        }
        closedir(d);
    }
}

bool dct_outputs_check_dir(const char *dir, char *err, size_t err_size)
{
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/') {
        --n;
    }
    if (n == 0 || n > DCT_OUTPUTS_DIR_MAX) {
        snprintf(err, err_size, "--out '%.200s%s': expected a folder path of 1 to %d characters (got %zu)",
                 dct_path_shown(dir), n > 200 ? "..." : "", DCT_OUTPUTS_DIR_MAX, n);
        return false;
    }
    size_t base = n;
    while (base > 0 && dir[base - 1] != '/') {
        --base;
    }
    if (n - base > DCT_OUTPUTS_BASE_MAX) {
        snprintf(err, err_size, "--out '%.200s...': expected a last folder name of at most %d characters (got %zu)",
                 dct_path_shown(dir), DCT_OUTPUTS_BASE_MAX, n - base);
        return false;
    }
    struct stat st;
    if (lstat(dir, &st) == 0 && !is_dir(dir)) {
        snprintf(err, err_size, "--out '%s': exists and is not a folder", dct_path_shown(dir));
        return false;
    }
    if (lstat(dir, &st) != 0 && errno == ENOTDIR) {
        snprintf(err, err_size, "--out '%s': a part of the path is a file, not a folder", dct_path_shown(dir));
        return false;
    }
    return true;
}

/// The real folder that holds dir (dir resolved if it exists, else its parent): the same
/// lock for every spelling of DIR. False when neither can be resolved.
static bool real_parent(const char *dir, const char *parent, char *out)
{
    char real[PATH_MAX];
    if (realpath(dir, real)) {
        char *slash = strrchr(real, '/');
        if (slash == real) {
            slash[1] = '\0'; // "/x" -> "/"; "/" stays "/"
        } else if (slash) {
            *slash = '\0';
        }
        memcpy(out, real, strlen(real) + 1);
        return true;
    }
    return realpath(parent, out) != NULL;
}

int dct_outputs_lock_parent(const char *dir, char *created, size_t created_size, char *err, size_t err_size)
{
    if (created && created_size) {
        created[0] = '\0';
    }
    char parent[DCT_PATH_MAX], made[DCT_PATH_MAX], lock_path[PATH_MAX];
    const char *base;
    split_dir(dir, parent, sizeof parent, &base);
    // Another run's abort may remove an empty parent it made between our mkdir and our
    // lock: then the locked folder is no longer the one at that path, and we start again.
    for (int attempt = 0; attempt < 50; ++attempt) {
        made[0] = '\0';
        if (created && dct_mkdirs_noting(parent, made, sizeof made) != DCT_OK) {
            snprintf(err, err_size, "cannot create output folder '%s' (%s)", dct_path_shown(dir), strerror(errno));
            return -1;
        }
        if (made[0] && created && created_size && !created[0]) {
            snprintf(created, created_size, "%s", made);
        }
        if (!real_parent(dir, parent, lock_path)) {
            continue;
        }
        int fd = open(lock_path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (fd < 0) {
            continue;
        }
        struct stat held, now;
        if (flock(fd, LOCK_EX) == 0 && fstat(fd, &held) == 0 && stat(lock_path, &now) == 0 &&
            held.st_dev == now.st_dev && held.st_ino == now.st_ino) {
            return fd;
        }
        close(fd);
    }
    snprintf(err, err_size, "cannot lock the folder that holds '%s' (%s)", dct_path_shown(dir), strerror(errno));
    return -1;
}

void dct_outputs_remove_created(const char *dir, const char *created)
{
    if (!created[0]) {
        return;
    }
    char p[DCT_PATH_MAX];
    if (!path_printf(p, sizeof p, "%s", dir)) {
        return;
    }
    size_t keep = strlen(created);
    for (;;) {
        if (rmdir(p) != 0 && errno != ENOENT) {
            break; // in use (not empty): kept, and so are its parents
        }
        char *slash = strrchr(p, '/');
        if (!slash || (size_t)(slash - p) < keep) {
            break;
        }
        *slash = '\0';
    }
}

/// Removes what killed runs left, creates missing parents and the staging folder and locks
/// it, all under the parent lock. false with a message on failure.
static bool make_stage(dct_outputs *o, char *err, size_t err_size)
{
    char parent[DCT_PATH_MAX];
    const char *base;
    split_dir(o->dir, parent, sizeof parent, &base);
    for (int attempt = 0; attempt < 50; ++attempt) {
        char made[DCT_PATH_MAX];
        int parent_fd = dct_outputs_lock_parent(o->dir, made, sizeof made, err, err_size);
        if (parent_fd < 0) {
            return false;
        }
        if (made[0] && !o->created[0]) {
            memcpy(o->created, made, sizeof made);
        }
        recover(o->dir, parent, base);
        bool ok = is_dir(o->dir) ? path_printf(o->stage, sizeof o->stage, "%s/%sXXXXXX", o->dir, STAGING_TAG)
                                 : path_printf(o->stage, sizeof o->stage, "%s/.%s%sXXXXXX", parent, base, STAGING_TAG);
        if (ok && !mkdtemp(o->stage)) {
            ok = false;
        }
        int saved = errno;
        if (ok && ((o->lock_fd = open(o->stage, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)) < 0 ||
                   flock(o->lock_fd, LOCK_EX) != 0)) {
            saved = errno;
            dct_remove_tree(o->stage);
            ok = false;
        }
        if (!ok) {
            o->stage[0] = '\0';
        }
        close(parent_fd);
        if (ok) {
            return true;
        }
        if (saved != ENOENT || is_dir(parent)) { // else a parent removed meanwhile by another run's abort
            snprintf(err, err_size, "cannot create a staging folder for '%s' (%s)", dct_path_shown(o->dir),
                     strerror(saved));
            return false;
        }
    }
    snprintf(err, err_size, "cannot create a staging folder for '%s' (its parent keeps disappearing)",
             dct_path_shown(o->dir));
    return false;
}

/// The run's inputs (dct_outputs_protect_input): each file's identity and its folder's.
typedef struct input_file {
    dev_t dev;
    ino_t ino;
    char *path;
    char *folder;     ///< the absolute real path of the folder that holds it
    const char *what; ///< "input" or "evaluation store", for the refusal's message
} input_file;
static input_file *inputs = NULL;
static size_t input_count = 0, input_cap = 0;
static pthread_mutex_t inputs_mutex = PTHREAD_MUTEX_INITIALIZER;

static void protect_one(const char *path, const struct stat *st, const char *what)
{
    char parent[DCT_PATH_MAX], folder[PATH_MAX];
    snprintf(parent, sizeof parent, "%s", path);
    char *slash = strrchr(parent, '/');
    if (slash == parent)
        slash[1] = '\0';
    else if (slash)
        *slash = '\0';
    else
        snprintf(parent, sizeof parent, ".");
    if (!realpath(parent, folder)) return;
    if (input_count == input_cap) {
        size_t cap = input_cap ? 2 * input_cap : 16;
        input_file *grown = realloc(inputs, cap * sizeof *grown);
        if (!grown) return;
        inputs = grown;
        input_cap = cap;
    }
    input_file *f = &inputs[input_count];
    f->path = strdup(path); // kept for the process's life: the registry is never emptied
    f->folder = strdup(folder);
    if (!f->path || !f->folder) {
        free(f->path);
        free(f->folder);
        return;
    }
    f->dev = st->st_dev;
    f->ino = st->st_ino;
    f->what = what;
    ++input_count;
}

static void protect(const char *path, const char *what)
{
    pthread_mutex_lock(&inputs_mutex);
    struct stat st;
    bool link = path && lstat(path, &st) == 0 && S_ISLNK(st.st_mode);
    if (path && lstat(path, &st) == 0) protect_one(path, &st, what);
    // A link's target too: the file the run actually reads.
    if (link && stat(path, &st) == 0 && S_ISREG(st.st_mode)) {
        char real[PATH_MAX];
        if (realpath(path, real)) protect_one(real, &st, what);
    }
    pthread_mutex_unlock(&inputs_mutex);
}

void dct_outputs_protect_input(const char *path)
{
    protect(path, "input");
}

void dct_outputs_protect_store(const char *path)
{
    char aux[PATH_MAX + 8];
    protect(path, "evaluation store");
    snprintf(aux, sizeof aux, "%s-wal", path);
    protect(aux, "evaluation store");
    snprintf(aux, sizeof aux, "%s-shm", path);
    protect(aux, "evaluation store");
}

/// Whether folder `dir` (its stat) is `folder` or one of its ancestors: a result folder replaced
/// whole takes everything below it.
static bool folder_within(const struct stat *dir, const char *folder)
{
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s", folder);
    for (;;) {
        struct stat st;
        if (stat(path, &st) == 0 && st.st_dev == dir->st_dev && st.st_ino == dir->st_ino) return true;
        char *slash = strrchr(path, '/');
        if (!slash || slash == path) return false; // "/" is never a result folder
        *slash = '\0';
    }
}

bool dct_outputs_replaces_input(const char *dest, char *err, size_t err_size)
{
    struct stat st;
    if (lstat(dest, &st) != 0) return false;
    bool hit = false;
    pthread_mutex_lock(&inputs_mutex);
    for (size_t i = 0; i < input_count && !hit; ++i) {
        const input_file *f = &inputs[i];
        bool same = st.st_dev == f->dev && st.st_ino == f->ino;
        bool holds = !same && S_ISDIR(st.st_mode) && folder_within(&st, f->folder);
        if (same || holds) {
            hit = true;
            snprintf(err, err_size, "the result '%s' would replace %s %s '%s': choose another --out%s",
                     dct_path_shown(dest), same ? "this run's" : "the folder of this run's", f->what,
                     dct_path_shown(f->path), strcmp(f->what, "input") == 0 ? "" : " or --store");
        }
    }
    pthread_mutex_unlock(&inputs_mutex);
    return hit;
}

/// Whether a staged entry would replace an input of the run when moved into DIR.
static bool staged_replaces_input(const char *stage, const char *dir, char *err, size_t err_size)
{
    DIR *d = opendir(stage);
    if (!d) return false;
    bool hit = false;
    for (struct dirent *e = readdir(d); e && !hit; e = readdir(d)) {
        char to[8192];
        if (e->d_name[0] != '.' && path_printf(to, sizeof to, "%s/%s", dir, e->d_name))
            hit = dct_outputs_replaces_input(to, err, err_size);
    }
    closedir(d);
    return hit;
}

dct_status dct_outputs_begin(dct_outputs *o, const char *dir, char *err, size_t err_size)
{
    memset(o, 0, sizeof *o);
    o->lock_fd = -1;
    if (!dct_outputs_check_dir(dir, err, err_size)) {
        return DCT_ERR_IO;
    }
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/') {
        --n;
    }
    snprintf(o->dir, sizeof o->dir, "%.*s", (int)n, dir);
    // Held for the whole set-up, so that the interrupt watcher's abort never runs inside it.
    pthread_mutex_lock(&outputs_mutex);
    bool ok = make_stage(o, err, err_size);
    if (ok) {
        o->active = true;
        active = o;
    }
    pthread_mutex_unlock(&outputs_mutex);
    if (!ok) {
        dct_outputs_abort(o);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}

char *dct_outputs_path(const dct_outputs *o, const char *name, char *out, size_t out_size)
{
    if (strlen(name) > DCT_OUTPUTS_NAME_MAX) {
        out[0] = '\0';
        return out;
    }
    return dct_path_join(out, out_size, o->stage, name);
}

/// Syncs every staged file, then writes the marker: from now on the set is complete.
/// Refuses (before the marker) when a file would have to replace a folder or the reverse.
static bool write_marker(const char *stage, const char *dir, char *err, size_t err_size)
{
    DIR *d = opendir(stage);
    if (!d) {
        snprintf(err, err_size, "cannot read the staging folder '%s'", dct_path_shown(stage));
        return false;
    }
    char path[8192], target[8192];
    bool ok = true;
    for (struct dirent *e = readdir(d); e && ok; e = readdir(d)) {
        if (e->d_name[0] != '.') {
            if (!path_printf(path, sizeof path, "%s/%s", stage, e->d_name) ||
                !path_printf(target, sizeof target, "%s/%s", dir, e->d_name)) {
                snprintf(err, err_size, "nothing written to '%s': the path of '%s' is too long", dct_path_shown(dir),
                         dct_path_shown(e->d_name));
                ok = false;
                break;
            }
            // A symbolic link in DIR counts as a file: the rename replaces it.
            if (exists(target) && is_real_dir(target) != is_real_dir(path)) {
                snprintf(err, err_size, "nothing written to '%s': '%s' is in the way (%s)", dct_path_shown(dir),
                         dct_path_shown(target),
                         is_real_dir(target) ? "a folder where a file goes" : "a file where a folder goes");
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
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    ok = fd >= 0 && fsync(fd) == 0;
    if (fd >= 0) {
        close(fd);
    }
    sync_path(stage);
    if (!ok) {
        snprintf(err, err_size, "cannot write in the staging folder '%s' (%s)", dct_path_shown(stage), strerror(errno));
    }
    return ok;
}

/// Removes the staging folder and the folders created for it; call with the mutex held.
/// The created folders go under the parent lock, so that no other run's begin is between
/// its mkdir and its staging folder when they are removed.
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
        char err[256];
        int parent_fd = dct_outputs_lock_parent(o->dir, NULL, 0, err, sizeof err);
        dct_outputs_remove_created(o->dir, o->created);
        if (parent_fd >= 0) {
            close(parent_fd);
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
    // Under the parent lock: no other run's commit or recovery moves files into DIR
    // meanwhile, so the set lands whole (the last complete set wins).
    int parent_fd = dct_outputs_lock_parent(o->dir, NULL, 0, err, err_size);
    if (parent_fd >= 0 && staged_replaces_input(o->stage, o->dir, err, err_size)) {
        close(parent_fd);
        abort_locked(o);
        pthread_mutex_unlock(&outputs_mutex);
        return DCT_ERR_USAGE;
    }
    bool ok = parent_fd >= 0 && write_marker(o->stage, o->dir, err, err_size);
    if (ok && !finish_commit(o->stage, o->dir)) {
        // The set is complete and journalled: the next run into this folder finishes it.
        snprintf(err, err_size, "cannot move the result files into '%s' (%s); the next run into it finishes the move",
                 dct_path_shown(o->dir), strerror(errno));
        o->stage[0] = '\0';
        ok = false;
    }
    if (parent_fd >= 0) {
        close(parent_fd);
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
