// SPDX-License-Identifier: MIT
/// Energy balance of a full shift: engine work in = delta kinetic + delta potential
/// (springs, meshes, bearings) + damping + clutch friction + road losses (+ the lock
/// stabilisation work, which must be negligible). The issue asks for 0.5 %; the model
/// is derived from a Lagrangian, so the ledger closes to the integrator's accuracy.
#include <math.h>

#include "check.h"
#include "sim_fixture.h"

static void check_balance(const char *stage, dct_fidelity fidelity, dct_shift_control control)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.stage = stage;
    opt.fidelity = fidelity;
    opt.record_trace = true;
    dct_problem_error err;
    if (dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    f.problem->shift->control = control;
    f.model = dct_model_create(f.problem, NULL, 0);
    f.result = dct_sim_result_create();
    CHECK(dct_sim_run(f.model, &opt, f.result) == DCT_OK);
    const dct_energy *e = &f.result->energy;
    double out = (e->kinetic_end_j - e->kinetic_start_j) + (e->potential_end_j - e->potential_start_j) + e->damping_j +
                 e->friction_j + e->road_j + e->constraint_j;
    double rel = fabs(e->source_work_j - out) / e->source_work_j;
    printf("%s %s %s: engine work %.3f J, accounted %.3f J, relative residual %.2e\n", stage,
           fidelity == DCT_FIDELITY_FULL ? "full" : "fast",
           control == DCT_SHIFT_CONTROL_PAPER ? "paper" : "coordinated", e->source_work_j, out, rel);
    CHECK(rel < 5e-3); // the bound
    CHECK(rel < 1e-6); // what a consistent model and rtol 1e-6 give
    // Every term is really exercised, so the balance is not trivially met.
    CHECK(e->friction_j > 0.05 * e->source_work_j);
    // The paper's open-loop release excites the driveline; the coordinated handover is made
    // not to (no torque hole), so there the damping term is only required to be exercised.
    CHECK(e->damping_j > (control == DCT_SHIFT_CONTROL_PAPER ? 1e-3 : 1e-4) * e->source_work_j);
    CHECK(e->road_j > 0.01 * e->source_work_j);
    // The springs carry energy at both ends (preloaded before, loaded by the drive after);
    // their difference is a snapshot of the post-lock shuffle at the run's end (now 0.5 s
    // after t_sync, the shuffle window), so it may be anything and is not asserted.
    CHECK(e->potential_start_j > 1.0 && e->potential_end_j > 1.0);
    CHECK(fabs(e->constraint_j) < 1e-6 * e->source_work_j);
    // Friction is dissipation: never negative.
    CHECK(e->friction_j > 0.0 && e->damping_j > 0.0);
    fixture_free(&f);
}

int main(void)
{
    for (int c = 0; c < 2; ++c) {
        dct_shift_control control = c == 0 ? DCT_SHIFT_CONTROL_COORDINATED : DCT_SHIFT_CONTROL_PAPER;
        check_balance("early", DCT_FIDELITY_FULL, control);
        check_balance("final", DCT_FIDELITY_FULL, control);
        check_balance("early", DCT_FIDELITY_FAST, control);
        check_balance("final", DCT_FIDELITY_FAST, control);
    }
    return check_report("test_energy");
}
