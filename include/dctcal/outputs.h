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
#ifndef DCTCAL_OUTPUTS_H
#define DCTCAL_OUTPUTS_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

typedef struct dct_outputs {
    char dir[4096];     ///< the target folder, as given (trailing '/' removed)
    char stage[4096];   ///< the private staging folder
    char created[4096]; ///< the topmost parent folder this run created ("" if none)
    int lock_fd;        ///< the staging folder, opened and flock-ed while the run lives
    bool active;
} dct_outputs;

/// Finishes or removes what killed runs left for `dir`, then creates the staging folder
/// (and any missing parent of `dir`). DCT_ERR_IO with a message naming `dir` on failure.
dct_status dct_outputs_begin(dct_outputs *o, const char *dir, char *err, size_t err_size);

/// The staged path of result file `name` (a plain name, no '/'). Returns out.
char *dct_outputs_path(const dct_outputs *o, const char *name, char *out, size_t out_size);

/// Moves every staged file into DIR (see above). Safe against SIGINT/SIGTERM: an
/// interrupt waits until the commit is done. DCT_ERR_IO with a message on failure.
dct_status dct_outputs_commit(dct_outputs *o, char *err, size_t err_size);

/// Removes the staging folder and the parent folders the run created. Safe to call twice
/// and after a commit, and on a zeroed struct (nothing to do).
void dct_outputs_abort(dct_outputs *o);

/// For the interrupt watcher: aborts the active run's outputs and keeps every other commit
/// and abort from starting (the process is about to exit). Returns the target folder of
/// the aborted outputs, or NULL if there were none.
const char *dct_outputs_abandon_for_exit(void);

#endif
