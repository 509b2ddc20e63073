// SPDX-License-Identifier: MIT
/// Full fidelity as the default problem's solver section runs it (ERKStep, Cash-Karp,
/// full_tolerance_factor 20) against a tight BDF run (rtol 1e-8, atols x 1e-3, no factor) on
/// c3180af's physics (bench/c3180af_physics.yaml, where the trajectory converges: no lash).
/// The bounds are the bench's (results/bench_simulate.md): shift time 0.01 ms, hub speed std
/// 0.01 rpm, friction loss 0.01 J, the on-coming hub trace 0.006 rpm RMS from the command on.
/// Over factors 16-24 the loss error scatters between 0.0005 and 0.0063 J with rounding.
#include <math.h>

#include "../bench/trace_compare.h"
#include "check.h"
#include "dctcal/metrics.h"
#include "sim_fixture.h"

static double hub_rms(const dct_sim_result *a, const dct_sim_result *b, double dt)
{
    long rows = 0;
    double rms = hub_rms_difference(a, b, dt, &rows);
    return rows > 1000 ? rms : NAN; // the shift has ~4 000 grid rows
}

static void run(fixture *f, bool reference, dct_metrics *m)
{
    dct_problem_error err;
    if (dct_problem_load("bench/c3180af_physics.yaml", &f->problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    dct_solver_def *sv = &f->problem->solver;
    CHECK(sv->integrator_full == DCT_INTEGRATOR_ERK && sv->full_tolerance_factor == 20.0); // as shipped
    if (reference) {
        sv->integrator_full = DCT_INTEGRATOR_BDF;
        sv->full_tolerance_factor = 1.0;
        sv->rtol = 1e-8;
        sv->atol_angle_rad *= 1e-3;
        sv->atol_speed_radps *= 1e-3;
        sv->atol_displacement_m *= 1e-3;
    }
    f->model = dct_model_create(f->problem, NULL, 0);
    f->result = dct_sim_result_create();
    dct_run_options opt = dct_run_options_default();
    CHECK(dct_sim_run(f->model, &opt, f->result) == DCT_OK);
    CHECK(dct_metrics_compute(f->model, f->result, m) == DCT_OK);
}

int main(void)
{
    fixture erk = {0}, ref = {0};
    dct_metrics me, mr;
    run(&erk, false, &me);
    run(&ref, true, &mr);
    double rms = hub_rms(erk.result, ref.result, erk.problem->solver.output_interval_s);
    printf("ERK %ld steps, BDF reference %ld: d shift time %.5f ms, d hub std %.5f rpm, d loss %.5f J, hub RMS "
           "%.5f rpm\n",
           erk.result->steps, ref.result->steps, 1e3 * (me.shift_time_s - mr.shift_time_s),
           me.hub_speed_std_rpm - mr.hub_speed_std_rpm, me.friction_loss_j - mr.friction_loss_j, rms);
    CHECK(me.stick_slip_count == mr.stick_slip_count);
    CHECK(fabs(me.shift_time_s - mr.shift_time_s) < 1e-5);
    CHECK(fabs(me.hub_speed_std_rpm - mr.hub_speed_std_rpm) < 0.01);
    CHECK(fabs(me.friction_loss_j - mr.friction_loss_j) < 0.01);
    CHECK(rms < 0.006);
    CHECK(erk.result->steps * 10 < ref.result->steps); // the comparison is against a far finer run
    fixture_free(&erk);
    fixture_free(&ref);
    return check_report("test_erk_accuracy");
}
