// SPDX-License-Identifier: MIT
/// What the search commands (calibrate, optimize, sweep, compare) share: the problem and
/// store set-up, the batch with its progress output and signal handling, single-point
/// selection and the trial CSV.
#ifndef DCTCAL_CLI_SEARCH_CLI_H
#define DCTCAL_CLI_SEARCH_CLI_H

#include <stdbool.h>

#include "cli.h"
#include "dctcal/calibrate.h"
#include "dctcal/evalstore.h"

typedef struct search_setup {
    dct_problem *problem;
    dct_model *model;
    char key[160];              ///< problem name + content hash: the store key
    dct_fidelity fidelity;
    unsigned threads;
    const char *method;
    bool resume, quiet;
    dct_evalstore *store;
    const char **settings;      ///< --set NAME=VALUE, in order (owned, any number)
    size_t setting_count;
} search_setup;

/// Loads the problem, reads the common options, opens the store. Returns an exit code;
/// call search_setup_free whatever it returns.
int search_setup_open(const cli_args *a, const char *out_dir, search_setup *s);
void search_setup_free(search_setup *s);

/// Runs the batch with progress and SIGINT/SIGTERM handling; returns an exit code.
int search_run_batch(const char *command, search_setup *s, dct_calib_task *tasks, size_t n, bool verify);

/// "full" or "fast".
const char *fidelity_label(dct_fidelity f);

/// Fills pt from --stage / --life-km (default: the first stage); returns an exit code.
int search_single_point(const cli_args *a, search_setup *s, dct_calib_point *pt);

/// Every trial of a search, in request order, as CSV (atomic write).
dct_status write_trials_csv(const char *path, const dct_search_result *r);

#endif
