// SPDX-License-Identifier: MIT
/// What the search commands (calibrate, optimize, sweep, compare) share: the problem and
/// store set-up, the batch with its progress output and signal handling, single-point
/// selection and the trial CSV.
#ifndef DCTCAL_CLI_SEARCH_CLI_H
#define DCTCAL_CLI_SEARCH_CLI_H

#include <stdbool.h>

#include "cli/cli.h"
#include "dctcal/calibrate.h"
#include "dctcal/evalstore.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"

/// A batch runner with dct_calib_run_batch's contract (calibrate's MPI batch is another).
typedef dct_status (*search_batch_fn)(const dct_calib_batch *b, dct_calib_task *tasks, size_t n, char *msg,
                                      size_t msg_size);

typedef struct search_setup {
    dct_problem *problem;
    dct_model *model;
    char key[160]; ///< problem name + content hash: the store key
    dct_fidelity fidelity;
    unsigned threads;
    const char *method;
    bool resume, quiet;
    dct_evalstore *store;
    const char **settings; ///< --set NAME=VALUE, in order (owned, any number)
    size_t setting_count;
    dct_calib_point *points; ///< every stage and life point of the problem (owned)
    size_t point_count;
    int store_lock_fd;             ///< flock on the store file, -1 if not taken
    char out_dir[DCT_PATH_MAX];    ///< --out as given
    char store_path[DCT_PATH_MAX]; ///< the store file
    char created[DCT_PATH_MAX];    ///< the topmost folder this run created for out_dir ("" if none)
    bool store_created;            ///< this run created the store file
    bool store_opened;             ///< SQLite was given the store (it may have made -wal, -shm)
    bool keep;                     ///< the batch ran: the store and out_dir stay whatever follows
    search_batch_fn run_batch;     ///< NULL = dct_calib_run_batch (threads)
    double stored_step[2];         ///< the label map's resolution of rise rate and maximum pressure (0 = none)
} search_setup;

/// Step 1, touches no file: loads the problem (exit 3 if its points would be ambiguous in
/// the tables or the store), reads the common options (exit 2). A command validates its own
/// options between step 1 and step 2, so that a usage error never creates or empties a store.
/// Call search_setup_free whatever it returns.
int search_setup_load(const cli_args *a, const char *out_dir, search_setup *s);

/// The search definition `method` runs with in this set-up: the problem's, then every --set.
/// False when it cannot be made (the set-up's own checks report why).
bool search_setup_def(const search_setup *s, const char *method, dct_search_def *def);
/// Step 2: creates out_dir, locks the store (a second run on it is refused with exit 1),
/// checks that out_dir takes a file, empties the default store of a fresh run and opens
/// the store. No path is followed through a symbolic link (the store, its -wal and -shm,
/// the write check). Returns an exit code. Until search_run_batch starts the batch,
/// search_setup_free removes the store file and the folders this run created, so a failed
/// or refused run leaves nothing new behind.
int search_setup_open_store(const cli_args *a, const char *out_dir, search_setup *s);
void search_setup_free(search_setup *s);

/// The batch of a set-up: its problem, model, store, method, fidelity, threads, settings and
/// stored steps, the interrupt flag; no verification, no progress (callers set those).
dct_calib_batch search_batch(const search_setup *s);

/// Runs the batch with progress and SIGINT/SIGTERM handling; returns an exit code.
int search_run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify);
/// Step 3: begins the staging folder of out in *outs (dctcal/outputs.h), then runs the batch.
/// Returns an exit code; dct_outputs_abort(outs) is safe whatever it returns.
int search_stage_and_run(const char *command, const char *out, search_setup *s, dct_outputs *outs,
                         dct_calib_task *tasks, size_t n, bool verify);

/// After the batch: the smoothed life curves of every level (dct_calib_smooth_maps), with the
/// batch's threads, store and signal handling; returns an exit code.
int search_smooth_maps(const char *command, search_setup *s, const dct_calib_task *tasks, const size_t *life,
                       size_t levels, size_t n_life, const size_t *stages, size_t n_stage, dct_calib_map_entry *out,
                       dct_calib_map_entry *stage_out, size_t *rechecks);

/// "full" or "fast".
const char *fidelity_label(dct_fidelity f);

/// Fills pt from --stage / --life-km (default: the first stage); returns an exit code.
int search_single_point(const cli_args *a, search_setup *s, dct_calib_point *pt);

/// Every trial of a search, in request order, as CSV (atomic write).
dct_status write_trials_csv(const char *path, const dct_search_result *r);

#endif
