// SPDX-License-Identifier: MIT
/// Shift-level physics: (1) with a negative friction gradient above the self-excitation
/// threshold (c_f > c_crit, docs/model.md 2.5) the on-coming hub shows self-excited oscillation
/// growing toward lock-up (section 2.2.2, Fig. 5), stronger at the final stage than at the early
/// stage (Fig. 17); with a positive gradient it does not grow. Issue 11: the default problem
/// (Fig. 17 k per rpm, transfer damping from zeta_T = 0.03) sits below the threshold, so the
/// test runs the reference-k file under eq. (11) with the reference's transfer damping. (2) The default shift synchronises within 0.2-1.0 s at
/// medium settings at every stage.
#include <math.h>
#include <string.h>

#include "check.h"
#include "dctcal/metrics.h"
#include "sim_fixture.h"

/// RMS of the hub speed about its 10 ms moving average over grid rows in [a, b] (rpm).
static double oscillation_rpm(const dct_trace *tr, int col, double a, double b)
{
    double sum2 = 0.0;
    long n = 0;
    for (size_t i = 0; i < tr->row_count; ++i) {
        double t = dct_trace_at(tr, i, 0);
        if (t < a || t > b) {
            continue;
        }
        double mean = 0.0;
        long m = 0;
        for (size_t j = i >= 200 ? i - 200 : 0; j < tr->row_count && j < i + 200; ++j) {
            if (fabs(dct_trace_at(tr, j, 0) - t) <= 0.005) {
                mean += dct_trace_at(tr, j, (size_t)col);
                ++m;
            }
        }
        double d = dct_trace_at(tr, i, (size_t)col) - mean / (double)m;
        sum2 += d * d;
        ++n;
    }
    return sqrt(sum2 / (double)n);
}

typedef struct growth {
    double early_rpm, late_rpm, ratio, std_rpm;
} growth;

/// Oscillation in the first and last 40 % of the inertia phase (off-going open, on-coming slipping).
static growth slip_growth(const char *path, const char *stage, double gradient_override, dct_fidelity fidelity)
{
    fixture f = {0};
    dct_problem_error err;
    if (dct_problem_load(path, &f.problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    // Above the self-excitation threshold (docs/model.md 2.5, design 6.4): eq. (11) with the
    // reference k (c_f = 0.78-1.56 N m s/rad at the final stage) on the reference's transfer-shaft
    // damping of 1 N m s/rad (hub/transfer zeta 0.013, c_crit = 0.26 N m s/rad).
    f.problem->frictions[0].law = DCT_FRICTION_LINEAR;
    for (unsigned k = 0; k < f.problem->shaft_count; ++k) {
        if (strstr(f.problem->shafts[k].name, "transfer") != NULL) {
            f.problem->shafts[k].damping_nms_per_rad = 1.0;
        }
    }
    if (!isnan(gradient_override)) {
        // eq. (11) with the given k (eq. 10 cannot rise: its alpha would be negative).
        f.problem->frictions[0].law = DCT_FRICTION_LINEAR;
        for (unsigned s = 0; s < f.problem->frictions[0].stage_count; ++s) {
            f.problem->frictions[0].stages[s].k_per_mps = gradient_override;
        }
    }
    // The growth toward lock-up is the plant's (friction gradient against damping) under the
    // paper's open-loop release, which runs the inertia phase to lock-up. The coordinated
    // mode ends it at the micro-slip engagement hundreds of rpm before lock-up, so it has no
    // such window (tests/test_shift_control.c covers it).
    f.problem->shift->control = DCT_SHIFT_CONTROL_PAPER;
    f.model = dct_model_create(f.problem, NULL, 0);
    f.result = dct_sim_result_create();
    dct_run_options opt = dct_run_options_default();
    opt.stage = stage;
    opt.fidelity = fidelity;
    CHECK(dct_sim_run(f.model, &opt, f.result) == DCT_OK);
    const dct_sim_result *r = f.result;
    CHECK(r->synchronised);
    double span = r->t_sync_s - r->t_inertia_start_s;
    int col = dct_trace_column(r->trace, "even_hub_speed_rpm");
    growth g;
    g.early_rpm = oscillation_rpm(r->trace, col, r->t_inertia_start_s, r->t_inertia_start_s + 0.4 * span);
    g.late_rpm = oscillation_rpm(r->trace, col, r->t_sync_s - 0.4 * span, r->t_sync_s);
    g.ratio = g.late_rpm / g.early_rpm;
    dct_metrics m;
    CHECK(dct_metrics_compute(f.model, r, &m) == DCT_OK);
    g.std_rpm = m.hub_speed_std_rpm;
    printf("%-9s k=%-7s %s: oscillation %.2f -> %.2f rpm (x%.2f), hub std %.1f rpm\n", stage,
           isnan(gradient_override) ? "stage" : (gradient_override > 0 ? "+0.004" : "?"),
           fidelity == DCT_FIDELITY_FULL ? "full" : "fast", g.early_rpm, g.late_rpm, g.ratio, g.std_rpm);
    fixture_free(&f);
    return g;
}

static void negative_gradient_should_self_excite(void)
{
    const char *refk = "problems/sedan_dct6_refk.yaml";
    growth early = slip_growth(refk, "early", NAN, DCT_FIDELITY_FAST);
    growth final = slip_growth(refk, "final", NAN, DCT_FIDELITY_FAST);
    growth final_full = slip_growth(refk, "final", NAN, DCT_FIDELITY_FULL);
    growth positive = slip_growth(refk, "final", +0.004, DCT_FIDELITY_FAST);
    // Growth toward lock-up at the final stage, far more than at the early stage. "Grows" is
    // late/early > 2 (the growth criterion of the design's Hopf-threshold test, 8.5): issue 11
    // puts lash in the nominal plant, whose dead zone bounds the limit cycle sooner, so the former
    // > 4 (a ratio the lash-free plant printed) is not a physics bound.
    CHECK(final.ratio > 2.0);
    CHECK(final_full.ratio > 2.0);
    CHECK(final.ratio > 3.0 * early.ratio);
    CHECK(final.std_rpm > 1.2 * early.std_rpm);
    CHECK(final_full.std_rpm > 1.2 * early.std_rpm);
    // A positive gradient damps the slip mode: no growth.
    CHECK(positive.ratio < 1.5);
    CHECK(positive.ratio < 0.25 * final.ratio);
}

/// Loads and runs a problem in its own (default: coordinated) control mode. These ran in the
/// paper's mode while the sync was the slip's first zero crossing, which the micro-slip end
/// state (slip held near 25 rpm) never meets; with the band-and-dwell synchronisation (slip in
/// 0..50 rpm for 0.2 s) the coordinated end state synchronises and they run in the default mode.
static dct_status run_problem(fixture *f, const char *path, const dct_run_options *opt)
{
    dct_problem_error err;
    if (dct_problem_load(path, &f->problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    f->model = dct_model_create(f->problem, NULL, 0);
    f->result = dct_sim_result_create();
    return dct_sim_run(f->model, opt, f->result);
}

static void default_shift_should_synchronise_in_time(void)
{
    static const char *stages[] = {"early", "metaphase", "final"};
    for (int s = 0; s < 3; ++s) {
        fixture f = {0};
        dct_run_options opt = dct_run_options_default();
        opt.stage = stages[s];
        opt.record_trace = true;
        CHECK(run_problem(&f, "problems/sedan_dct6.yaml", &opt) == DCT_OK);
        dct_metrics m;
        CHECK(dct_metrics_compute(f.model, f.result, &m) == DCT_OK);
        printf("%s full, 20 bar/s, 5.5 bar: shift time %.4f s\n", stages[s], m.shift_time_s);
        CHECK(m.synchronised);
        CHECK(m.shift_time_s >= 0.2 && m.shift_time_s <= 1.0);
        fixture_free(&f);
    }
}

/// Another upshift is another problem file: 2nd -> 3rd swaps the clutch roles.
static void other_upshift_should_work_from_its_problem_file(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FAST;
    CHECK(run_problem(&f, "problems/sedan_dct6_2to3.yaml", &opt) == DCT_OK);
    CHECK(f.result->synchronised);
    CHECK_NEAR(f.model->old_gear_ratio, 2.05 * 70.0 / 17.0, 1e-3);
    CHECK_NEAR(f.model->new_gear_ratio, 39.0 / 30.0 * 70.0 / 17.0, 1e-3);
    dct_metrics m;
    CHECK(dct_metrics_compute(f.model, f.result, &m) == DCT_OK);
    printf("2->3 fast: shift time %.4f s\n", m.shift_time_s);
    CHECK(m.shift_time_s >= 0.2 && m.shift_time_s <= 1.0);
    // Before the command the engine turns at the 2nd-gear ratio, at the end at the 3rd-gear one.
    size_t last = f.result->trace->row_count - 1;
    double ratio0 = fixture_col(&f, "engine_speed_rpm", 0) / fixture_col(&f, "wheels_speed_rpm", 0);
    double ratio1 = fixture_col(&f, "engine_speed_rpm", last) / fixture_col(&f, "wheels_speed_rpm", last);
    CHECK_NEAR(ratio0, f.model->old_gear_ratio, 0.01 * f.model->old_gear_ratio);
    CHECK_NEAR(ratio1, f.model->new_gear_ratio, 0.05 * f.model->new_gear_ratio);
    fixture_free(&f);
}

/// Min and max of a trace column over grid rows with t in [a, b).
static void column_range(const fixture *f, const char *name, double a, double b, double *lo, double *hi)
{
    const dct_trace *tr = f->result->trace;
    *lo = INFINITY;
    *hi = -INFINITY;
    for (size_t i = 0; i < tr->row_count; ++i) {
        double t = dct_trace_at(tr, i, 0);
        if (t >= a && t < b) {
            double v = fixture_col(f, name, i);
            *lo = fmin(*lo, v);
            *hi = fmax(*hi, v);
        }
    }
}

/// Issue 11, backlash on: in steady driving before the command the old-gear path carries the
/// engine torque (~100 N m at the clutch, kN at the teeth), so its meshes must stay on the drive
/// flank, F > 0 throughout (a reversal would be a flank separation: rattle of a loaded path,
/// which the mesh excitation alone cannot cause while |F~| < F_mean, design 5.6). The idle new-gear
/// path carries only drag and may rattle through its lash (docs/model.md 2.2): printed, not
/// asserted. The preload starts on the drive flank: the first row carries the static load.
static void loaded_path_meshes_should_not_reverse_before_the_command(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.stage = "early";
    opt.fidelity = DCT_FIDELITY_FULL;
    CHECK(run_problem(&f, "problems/sedan_dct6.yaml", &opt) == DCT_OK);
    double t_cmd = f.result->t_command_s;
    CHECK(t_cmd > 0.1);
    static const char *loaded[] = {"gear1_mesh_force_n", "fd1_mesh_force_n"};
    static const char *idle[] = {"gear2_mesh_force_n", "fd2_mesh_force_n"};
    for (unsigned k = 0; k < 2; ++k) {
        double lo, hi;
        column_range(&f, loaded[k], 0.0, t_cmd, &lo, &hi);
        printf("before t_cmd %.3f s: loaded %-20s %8.0f .. %8.0f N\n", t_cmd, loaded[k], lo, hi);
        CHECK(lo > 0.0);
        CHECK(fixture_col(&f, loaded[k], 0) > 0.0);
        column_range(&f, idle[k], 0.0, t_cmd, &lo, &hi);
        printf("before t_cmd %.3f s: idle   %-20s %8.0f .. %8.0f N (rattle allowed)\n", t_cmd, idle[k], lo, hi);
    }
    fixture_free(&f);
}

int main(void)
{
    loaded_path_meshes_should_not_reverse_before_the_command();
    other_upshift_should_work_from_its_problem_file();
    negative_gradient_should_self_excite();
    default_shift_should_synchronise_in_time();
    return check_report("test_shift_dynamics");
}
