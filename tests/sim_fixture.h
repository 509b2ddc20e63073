// SPDX-License-Identifier: MIT
/// Test fixture: load a problem, compile it, run one simulation.
#ifndef DCTCAL_TESTS_SIM_FIXTURE_H
#define DCTCAL_TESTS_SIM_FIXTURE_H

#include <stdio.h>
#include <stdlib.h>

#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/sim.h"

typedef struct fixture {
    dct_problem *problem;
    dct_model *model;
    dct_sim_result *result;
} fixture;

/// Loads `path` and runs it with `opt`; aborts the test binary if loading fails.
static inline dct_status fixture_run(fixture *f, const char *path, const dct_run_options *opt)
{
    dct_problem_error err;
    if (dct_problem_load(path, &f->problem, &err) != DCT_OK) {
        fprintf(stderr, "cannot load %s: %s\n", path, err.message);
        exit(2);
    }
    char msg[256];
    f->model = dct_model_create(f->problem, msg, sizeof msg);
    if (!f->model) {
        fprintf(stderr, "cannot compile %s: %s\n", path, msg);
        exit(2);
    }
    f->result = dct_sim_result_create();
    dct_status st = dct_sim_run(f->model, opt, f->result);
    if (st != DCT_OK) {
        fprintf(stderr, "%s: run failed: %s\n", path, f->result->message);
    }
    return st;
}

static inline void fixture_free(fixture *f)
{
    dct_sim_result_destroy(f->result);
    dct_model_destroy(f->model);
    dct_problem_free(f->problem);
}

/// Value of column `name` at trace row `row` (aborts if the column is missing).
static inline double fixture_col(const fixture *f, const char *name, size_t row)
{
    int c = dct_trace_column(f->result->trace, name);
    if (c < 0) {
        fprintf(stderr, "no column %s\n", name);
        exit(2);
    }
    return dct_trace_at(f->result->trace, row, (size_t)c);
}

#endif
