// SPDX-License-Identifier: MIT
/// The solver counters of a run are summed over every integration segment: CVodeReInit and
/// ERKStepReInit zero the package's own counters at each clutch event, so reading them once
/// at the end gave only the last segment. Invariant: the summed RHS and root-function counts
/// equal the number of calls the callbacks themselves saw (every RHS call is the
/// integrator's, every root call too), for each integrator and fidelity, whatever the
/// number of re-inits.
#include "check.h"
#include "sim_fixture.h"

/// Runs the default problem with both fidelities' integrator (and max_order when > 0) replaced.
static dct_status run_default(fixture *f, dct_fidelity fidelity, dct_integrator integrator, unsigned max_order,
                              dct_friction_mode friction)
{
    dct_problem_error err;
    if (dct_problem_load("problems/sedan_dct6.yaml", &f->problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    f->problem->solver.integrator_full = integrator;
    f->problem->solver.integrator_fast = integrator;
    if (max_order > 0) {
        f->problem->solver.max_order = max_order;
    }
    f->model = dct_model_create(f->problem, NULL, 0);
    f->result = dct_sim_result_create();
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = fidelity;
    opt.friction_mode = friction;
    opt.record_trace = false;
    return dct_sim_run(f->model, &opt, f->result);
}

static void check_counters(const char *label, dct_fidelity fidelity, dct_integrator integrator,
                           dct_friction_mode friction)
{
    fixture f = {0};
    CHECK(run_default(&f, fidelity, integrator, 0, friction) == DCT_OK);
    const dct_sim_result *r = f.result;
    printf("%s: %ld re-inits, %ld steps, %ld RHS (callback %ld), %ld roots (callback %ld), %ld Jacobians, "
           "%ld error-test and %ld convergence failures\n",
           label, r->reinits, r->steps, r->rhs_evals, r->rhs_calls_seen, r->root_evals, r->root_calls_seen,
           r->jac_evals, r->err_test_fails, r->nonlin_conv_fails);
    CHECK(r->reinits > 0); // a shift has clutch events: several segments, so the sum is tested
    CHECK(r->rhs_evals == r->rhs_calls_seen);
    CHECK(r->root_evals == r->root_calls_seen);
    CHECK(r->rhs_evals >= r->steps); // every step evaluates the RHS at least once
    // CVODE evaluates the root functions at least once per accepted step (after each step).
    CHECK(r->root_evals >= r->steps);
    CHECK(integrator == DCT_INTEGRATOR_BDF ? r->jac_evals > 0 : r->jac_evals == 0);
    CHECK(r->err_test_fails >= 0 && r->nonlin_conv_fails >= 0);
    fixture_free(&f);
}

/// The regularised friction law forces BDF whatever the file's integrators; BDF's highest
/// order is 5, so a file for Adams or ERK with max_order 12 must still run (it aborted in
/// CVODE's set-up, with SUNDIALS' own text on stderr).
static void forced_bdf_should_run_a_file_for_higher_orders(void)
{
    fixture f = {0};
    CHECK(run_default(&f, DCT_FIDELITY_FAST, DCT_INTEGRATOR_ERK, 12, DCT_FRICTION_REGULARISED) == DCT_OK);
    CHECK(f.result->jac_evals > 0); // BDF ran
    fixture_free(&f);
}

int main(void)
{
    forced_bdf_should_run_a_file_for_higher_orders();
    check_counters("full Adams", DCT_FIDELITY_FULL, DCT_INTEGRATOR_ADAMS, DCT_FRICTION_EVENTS);
    check_counters("full ERK", DCT_FIDELITY_FULL, DCT_INTEGRATOR_ERK, DCT_FRICTION_EVENTS);
    check_counters("fast BDF", DCT_FIDELITY_FAST, DCT_INTEGRATOR_BDF, DCT_FRICTION_EVENTS);
    check_counters("fast Adams", DCT_FIDELITY_FAST, DCT_INTEGRATOR_ADAMS, DCT_FRICTION_EVENTS);
    return check_report("test_solver_counters");
}
