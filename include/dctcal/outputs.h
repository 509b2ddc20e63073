// SPDX-License-Identifier: MIT
/// A run's result files appear together or not at all. They are written into a private
/// staging folder (DIR/.dctcal-staging.XXXXXX, or PARENT/.NAME.dctcal-staging.XXXXXX while
/// DIR does not exist yet) and committed at the end:
///   1. every staged file is synced and a marker `.committing` is written (the journal);
///   2. each file is renamed into DIR (DIR is created now if it is new);
///   3. the staging folder is removed.
/// A run that fails or is interrupted removes its staging folder and the folders it
/// created, so a new DIR is not left behind. A staging folder left by a killed run is found
/// by the next run into the same DIR: with its marker the commit is rolled forward (the set
/// is complete), without it the folder is deleted. A live run's staging folder is locked
/// (flock) and never touched. The evaluation store is not an output: it is written in DIR
/// as the run goes (dctcal/evalstore.h).
///
/// Concurrent runs into one DIR: begin (recovery, staging folder creation and its flock),
/// commit and abort each hold an exclusive flock on the folder that holds DIR (its real
/// parent), so a commit is atomic relative to every other run: the last complete set wins,
/// never a mix. No entry of DIR is opened through a symbolic link: commit renames replace
/// a link planted under a result file's name, and a link named like a staging folder is
/// never entered.
///
/// Limits (no silent truncation): DIR is at most DCT_OUTPUTS_DIR_MAX characters and its
/// last name at most DCT_OUTPUTS_BASE_MAX; a staged name is at most DCT_OUTPUTS_NAME_MAX.
#ifndef DCTCAL_OUTPUTS_H
#define DCTCAL_OUTPUTS_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/fsutil.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The longest relative name a command stages: a file name (NAME_MAX, temporary suffixes
/// included) below one sub-folder (blindtest's cases/).
#define DCT_OUTPUTS_NAME_MAX 300
/// What the staging folder adds to DIR: "/.dctcal-staging.XXXXXX" inside DIR, or
/// ".NAME.dctcal-staging.XXXXXX" beside it (one more), plus ".dead" when an interrupt
/// removes it.
#define DCT_OUTPUTS_STAGE_EXTRA 29
/// The longest DIR: every staged path (DIR + staging + '/' + name) fits in PATH_MAX.
#define DCT_OUTPUTS_DIR_MAX (DCT_PATH_MAX - 1 - DCT_OUTPUTS_STAGE_EXTRA - 1 - DCT_OUTPUTS_NAME_MAX)
/// The longest last name of DIR: its staging folder's name (".NAME.dctcal-staging.XXXXXX")
/// must stay a valid file name (NAME_MAX 255).
#define DCT_OUTPUTS_BASE_MAX (255 - 24)

typedef struct dct_outputs {
    char dir[DCT_PATH_MAX];     ///< the target folder, as given (trailing '/' removed)
    char stage[DCT_PATH_MAX];   ///< the private staging folder
    char created[DCT_PATH_MAX]; ///< the topmost parent folder this run created ("" if none)
    int lock_fd;                ///< the staging folder, opened and flock-ed while the run lives
    bool active;
} dct_outputs;

/// A usable --out: not empty, within the limits above, and not an existing non-folder.
/// False with a message (for exit status 2) otherwise. Touches no file.
bool dct_outputs_check_dir(const char *dir, char *err, size_t err_size);

/// The lock every run into `dir` takes around begin, commit and abort (see above): the
/// folder that holds `dir`, opened and flock-ed. With `created` non-NULL the folder is
/// created if missing (the topmost folder created is copied into `created`); with NULL
/// nothing is created. Returns the descriptor (close it to
/// unlock), or -1 with a message naming the folder.
int dct_outputs_lock_parent(const char *dir, char *created, size_t created_size, char *err, size_t err_size);

/// Removes `dir` and its parents up to `created` (the topmost folder a run made, "" for
/// none), deepest first; stops at a folder that is not empty. Call with the parent lock.
void dct_outputs_remove_created(const char *dir, const char *created);

/// Finishes or removes what killed runs left for `dir`, then creates the staging folder
/// (and any missing parent of `dir`). DCT_ERR_IO with a message naming `dir` on failure.
dct_status dct_outputs_begin(dct_outputs *o, const char *dir, char *err, size_t err_size);

/// The staged path of result file `name` (a plain name, no '/'). Returns out, "" when the
/// name is longer than DCT_OUTPUTS_NAME_MAX or the path does not fit (every open of ""
/// fails, so nothing is written under a truncated name).
char *dct_outputs_path(const dct_outputs *o, const char *name, char *out, size_t out_size);

/// Registers a file this run reads (a problem, a label map, a measured shift and its sidecar):
/// no result may replace it. Files are told apart by device and inode, of the path and of what
/// a link there points to, so another spelling of the same file (./a, a symlink) is the same.
/// A path that cannot be examined is not an existing file and is not registered.
void dct_outputs_protect_input(const char *path);

/// The same for an evaluation store and its -wal and -shm journals, which --resume reads.
void dct_outputs_protect_store(const char *path);

/// Whether writing a result at `dest` would replace a registered input: `dest` is that file,
/// or a folder that holds one at any depth (a result folder is replaced whole). True with a message (naming
/// both, for exit status 2: choose another --out) in err.
bool dct_outputs_replaces_input(const char *dest, char *err, size_t err_size);

/// Moves every staged file into DIR (see above). Safe against SIGINT/SIGTERM: an
/// interrupt waits until the commit is done. DCT_ERR_IO with a message on failure;
/// DCT_ERR_USAGE, with nothing moved, when a result would replace an input of the run
/// (dct_outputs_protect_input).
dct_status dct_outputs_commit(dct_outputs *o, char *err, size_t err_size);

/// Removes the staging folder and the parent folders the run created. Safe to call twice
/// and after a commit, and on a zeroed struct (nothing to do).
void dct_outputs_abort(dct_outputs *o);

/// For the interrupt watcher: aborts the active run's outputs and keeps every other commit
/// and abort from starting (the process is about to exit). Returns the target folder of
/// the aborted outputs, or NULL if there were none.
const char *dct_outputs_abandon_for_exit(void);

#ifdef __cplusplus
}
#endif

#endif
