// SPDX-License-Identifier: MIT
/// A program built against an installed dctcal (tests/install/run.sh): loads a problem,
/// compiles its model and simulates one shift, so the link needs every dependency.
#include <math.h>
#include <stdio.h>

#include <dctcal/model.h>
#include <dctcal/problem.h>
#include <dctcal/sim.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: consumer PROBLEM.yaml\n");
        return 2;
    }
    dct_problem *problem = NULL;
    dct_problem_error perr;
    if (dct_problem_load(argv[1], &problem, &perr) != DCT_OK) {
        fprintf(stderr, "%s\n", perr.message);
        return 3;
    }
    char err[512] = "";
    dct_model *model = dct_model_create(problem, err, sizeof err);
    dct_sim_result *result = model ? dct_sim_result_create() : NULL;
    int rc = 1;
    if (result) {
        dct_run_options opt = dct_run_options_default();
        opt.fidelity = DCT_FIDELITY_FAST;
        if (dct_sim_run(model, &opt, result) == DCT_OK && result->synchronised) {
            printf("problem %s: %d bodies, synchronised at %.3f s\n", problem->name, model->body_count,
                   result->t_sync_s);
            rc = 0;
        } else {
            fprintf(stderr, "simulation failed: %s\n", result->message);
        }
    } else {
        fprintf(stderr, "model: %s\n", err);
    }
    dct_sim_result_destroy(result);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}
