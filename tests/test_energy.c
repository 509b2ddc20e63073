// SPDX-License-Identifier: MIT
/// Energy balance of a full shift: engine work in = delta kinetic + delta potential
/// (springs, meshes, bearings) + damping + clutch friction + road losses (+ the lock
/// stabilisation work, which must be negligible). The issue asks for 0.5 %; the model
/// is derived from a Lagrangian, so the ledger closes to the integrator's accuracy.
#include <math.h>
#include <stdlib.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/problem_edit.h"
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

/// The initial state is the static preload of the driveline accelerating as a rigid body: its
/// spring energy does not depend on the damping (relative speeds are 0, damping forces vanish)
/// nor on the friction law that carries the locked clutch's torque (regularised: with the slip
/// at which tanh carries it). A start that is not that equilibrium shows as extra spring energy
/// that the settling time burns off (it did: 76 859 J at damping x5, 2 047 J regularised).
static double start_energy(double damping_scale, dct_friction_mode mode)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.damping_scale = damping_scale;
    opt.friction_mode = mode;
    opt.record_trace = false;
    CHECK(fixture_run(&f, "problems/sedan_dct6.yaml", &opt) == DCT_OK);
    double e = f.result->energy.potential_start_j, t_cmd = f.result->t_command_s;
    printf("damping x%g, %s friction: spring energy at t = 0 %.4f J, command at %.4f s\n", damping_scale,
           mode == DCT_FRICTION_REGULARISED ? "regularised" : "event", e, t_cmd);
    CHECK(fabs(t_cmd - 0.3) < 0.01); // the settle time: no transient has cost speed
    fixture_free(&f);
    return e;
}

static void initial_preload_should_not_depend_on_damping_or_friction_law(void)
{
    double nominal = start_energy(1.0, DCT_FRICTION_EVENTS);
    const double scales[] = {0.1, 5.0, 9.5, 10.0};
    for (size_t k = 0; k < sizeof scales / sizeof scales[0]; ++k) {
        CHECK(fabs(start_energy(scales[k], DCT_FRICTION_EVENTS) - nominal) < 1e-3 * nominal);
    }
    CHECK(fabs(start_energy(1.0, DCT_FRICTION_REGULARISED) - nominal) < 1e-3 * nominal);
}

/// The lowest asymptote a problem may give (mu_k = DCT_FRICTION_MU_K_LOWEST, a recalibrated worn
/// lining's nearly linear fall) on the early stage, with a gradient at lock-up k steep enough that
/// eq. (10) meets the floor mu_min within the shift's slip: at v = ln((mu_s - mu_k)/(mu_min - mu_k))
/// / alpha, alpha = -k/(mu_s - mu_k), 6.2 m/s here (860 rpm at the on-coming clutch's radius). The
/// file loads, the run spends time at the floor, and the ledger closes as it does for the problem's
/// own law: the floor (mu constant, its slope 0) is dissipation like any other friction.
static void lowest_asymptote_should_keep_the_balance(void)
{
    char dir[] = "/tmp/dctcal_energy_XXXXXX", path[64], err[512] = "";
    dct_problem_doc *doc = NULL;
    CHECK(mkdtemp(dir) != NULL);
    snprintf(path, sizeof path, "%s/lowest.yaml", dir);
    CHECK(dct_problem_doc_read("problems/sedan_dct6.yaml", &doc, err, sizeof err) == DCT_OK);
    CHECK(doc && dct_problem_doc_set_number(doc, "frictions[0].stages[0].mu_k", DCT_FRICTION_MU_K_LOWEST, err,
                                            sizeof err) == DCT_OK);
    CHECK(doc && dct_problem_doc_set_number(doc, "frictions[0].stages[0].k_per_mps", -0.02, err, sizeof err) == DCT_OK);
    CHECK(doc && dct_problem_doc_remove(doc, "calibration.label_map", err, sizeof err) == DCT_OK); // no table
    CHECK(doc && dct_problem_doc_write(doc, path, NULL, err, sizeof err) == DCT_OK);
    dct_problem_doc_free(doc);
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.stage = "early";
    opt.fidelity = DCT_FIDELITY_FAST;
    dct_problem_error pe;
    dct_status st = dct_problem_load(path, &f.problem, &pe);
    if (st != DCT_OK) fprintf(stderr, "%s\n", pe.message);
    CHECK(st == DCT_OK); // the lowest asymptote is a value the loader takes
    if (st == DCT_OK) {
        f.model = dct_model_create(f.problem, NULL, 0);
        f.result = dct_sim_result_create();
        CHECK(f.model && dct_sim_run(f.model, &opt, f.result) == DCT_OK);
        const dct_energy *e = &f.result->energy;
        double out = (e->kinetic_end_j - e->kinetic_start_j) + (e->potential_end_j - e->potential_start_j) +
                     e->damping_j + e->friction_j + e->road_j + e->constraint_j;
        double rel = fabs(e->source_work_j - out) / e->source_work_j;
        printf("mu_k %g, k -0.02: engine work %.3f J, relative residual %.2e, %.3f s at the floor\n",
               DCT_FRICTION_MU_K_LOWEST, e->source_work_j, rel, f.result->mu_floor_time_s);
        CHECK(f.result->mu_floor_time_s > 0.0); // the floor crossing is exercised
        CHECK(rel < 1e-6);                      // as for the problem's own law
        CHECK(e->friction_j > 0.05 * e->source_work_j && fabs(e->constraint_j) < 1e-6 * e->source_work_j);
    }
    fixture_free(&f);
    unlink(path);
    rmdir(dir);
}

int main(void)
{
    lowest_asymptote_should_keep_the_balance();
    for (int c = 0; c < 2; ++c) {
        dct_shift_control control = c == 0 ? DCT_SHIFT_CONTROL_COORDINATED : DCT_SHIFT_CONTROL_PAPER;
        check_balance("early", DCT_FIDELITY_FULL, control);
        check_balance("final", DCT_FIDELITY_FULL, control);
        check_balance("early", DCT_FIDELITY_FAST, control);
        check_balance("final", DCT_FIDELITY_FAST, control);
    }
    initial_preload_should_not_depend_on_damping_or_friction_law();
    return check_report("test_energy");
}
