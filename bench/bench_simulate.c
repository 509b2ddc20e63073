// SPDX-License-Identifier: MIT
/// Simulation benchmark (issue: fidelity levels and benchmark). For each fidelity and
/// each integrator/tolerance candidate on the default problem: wall time per shift on
/// one core (best of N), CVODE steps, RHS evaluations, clutch events, and RHS
/// evaluations per Nyquist sample (2 x highest mesh-harmonic frequency x simulated
/// time), with the accuracy of each candidate against a tight-tolerance reference
/// (rtol 1e-9) on the four metrics and the on-coming hub speed trace.
///
/// usage: bench_simulate [PROBLEM.yaml] [--repeats N] [--out results/bench_simulate.md]
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/metrics.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/sim.h"
#include "trace_compare.h"

typedef struct candidate {
    dct_integrator integrator;
    double rtol;
} candidate;

typedef struct outcome {
    double wall_s, steps, rhs, events, sim_time_s, f_max_hz, nyquist_ratio;
    dct_metrics metrics;
    double hub_rms_err_rpm;
} outcome;

static dct_problem *load(const char *path)
{
    dct_problem *p = NULL;
    dct_problem_error err;
    if (dct_problem_load(path, &p, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(3);
    }
    return p;
}

/// Runs the problem with a solver override; returns the result (caller frees) and fills o.
static dct_sim_result *run(const char *path, dct_fidelity fid, candidate c, int repeats, outcome *o)
{
    dct_problem *p = load(path);
    p->solver.integrator_full = c.integrator;
    p->solver.integrator_fast = c.integrator;
    // Absolute tolerances scale with rtol around the problem file's own setting (the ratio
    // atol/rtol stays the file's), and the candidate's rtol is the one both fidelities use:
    // no full-fidelity factor.
    double scale = c.rtol / p->solver.rtol;
    p->solver.rtol = c.rtol;
    p->solver.full_tolerance_factor = 1.0;
    p->solver.atol_angle_rad *= scale;
    p->solver.atol_speed_radps *= scale;
    p->solver.atol_displacement_m *= scale;
    dct_model *m = dct_model_create(p, NULL, 0);
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = fid;
    dct_sim_result *r = dct_sim_result_create();
    double best = INFINITY;
    for (int k = 0; k < repeats; ++k) {
        if (dct_sim_run(m, &opt, r) != DCT_OK) {
            fprintf(stderr, "run failed: %s\n", r->message);
            exit(1);
        }
        best = fmin(best, r->wall_time_s);
    }
    o->wall_s = best;
    o->steps = (double)r->steps;
    o->rhs = (double)r->rhs_evals;
    o->events = (double)r->root_events;
    o->sim_time_s = r->t_end_s;
    // Nyquist floor uses the full-fidelity harmonic frequency even for fast runs (same shift).
    o->f_max_hz = r->max_mesh_frequency_hz;
    dct_metrics_compute(m, r, &o->metrics);
    dct_model_destroy(m);
    // The trace keeps pointers to nothing in the problem, so the problem can go.
    dct_problem_free(p);
    return r;
}

/// RMS difference of the on-coming hub speed between two traces over the shared grid rows.
static double hub_rms(const dct_sim_result *a, const dct_sim_result *b, double dt)
{
    long rows = 0;
    return hub_rms_difference(a, b, dt, &rows);
}

int main(int argc, char **argv)
{
    const char *path = "problems/sedan_dct6.yaml";
    const char *out_path = NULL;
    int repeats = 3;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--repeats") == 0 && i + 1 < argc) {
            repeats = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0) {
            printf("usage: bench_simulate [PROBLEM.yaml] [--repeats N] [--out FILE.md]\n");
            return 0;
        } else {
            path = argv[i];
        }
    }
    FILE *out = out_path ? fopen(out_path, "w") : stdout;
    if (!out) {
        perror(out_path);
        return 1;
    }
    dct_problem *p0 = load(path);
    double dt = p0->solver.output_interval_s;
    dct_problem_free(p0);
    static const candidate cands[] = {
        {DCT_INTEGRATOR_ADAMS, 1e-5}, {DCT_INTEGRATOR_ADAMS, 1e-6}, {DCT_INTEGRATOR_ADAMS, 1e-7},
        {DCT_INTEGRATOR_BDF, 1e-5},   {DCT_INTEGRATOR_BDF, 1e-6},   {DCT_INTEGRATOR_BDF, 1e-7},
        {DCT_INTEGRATOR_ERK, 2e-4},   {DCT_INTEGRATOR_ERK, 1e-4},   {DCT_INTEGRATOR_ERK, 1e-5},
    };
    static const char *const names[DCT_INTEGRATOR_COUNT] = {"Adams", "BDF", "ERK (Cash-Karp)"};
    fprintf(
        out,
        "| fidelity | integrator | rtol | wall/shift (s) | steps | RHS evals | clutch events | sim time (s) | f_max "
        "(Hz) | RHS/Nyquist | d shift time (ms) | d hub std (rpm) | d loss (J) | d stick-slip | hub RMS err (rpm) |\n");
    fprintf(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (int f = 0; f < 2; ++f) {
        dct_fidelity fid = f == 0 ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST;
        outcome ref_o;
        candidate ref_c = {DCT_INTEGRATOR_BDF, 1e-9};
        dct_sim_result *ref = run(path, fid, ref_c, 1, &ref_o);
        double f_max = ref_o.f_max_hz;
        if (fid == DCT_FIDELITY_FAST) {
            outcome full_o;
            dct_sim_result *full = run(path, DCT_FIDELITY_FULL, (candidate){DCT_INTEGRATOR_ADAMS, 1e-6}, 1, &full_o);
            f_max = full_o.f_max_hz;
            dct_sim_result_destroy(full);
        }
        for (size_t k = 0; k < sizeof cands / sizeof cands[0]; ++k) {
            outcome o;
            dct_sim_result *r = run(path, fid, cands[k], repeats, &o);
            double nyq = 2.0 * f_max * o.sim_time_s;
            o.hub_rms_err_rpm = hub_rms(r, ref, dt);
            fprintf(out,
                    "| %s | %s | %.0e | %.4f | %.0f | %.0f | %.0f | %.3f | %.0f | %.2f | %.3f | %.2f | %.2f | %d | "
                    "%.3f |\n",
                    fid == DCT_FIDELITY_FULL ? "full" : "fast", names[cands[k].integrator], cands[k].rtol, o.wall_s,
                    o.steps, o.rhs, o.events, o.sim_time_s, f_max, o.rhs / nyq,
                    1e3 * (o.metrics.shift_time_s - ref_o.metrics.shift_time_s),
                    o.metrics.hub_speed_std_rpm - ref_o.metrics.hub_speed_std_rpm,
                    o.metrics.friction_loss_j - ref_o.metrics.friction_loss_j,
                    (int)o.metrics.stick_slip_count - (int)ref_o.metrics.stick_slip_count, o.hub_rms_err_rpm);
            fflush(out);
            dct_sim_result_destroy(r);
        }
        fprintf(
            out,
            "| %s | BDF (reference) | 1e-09 | %.4f | %.0f | %.0f | %.0f | %.3f | %.0f | %.2f | 0 | 0 | 0 | 0 | 0 |\n",
            fid == DCT_FIDELITY_FULL ? "full" : "fast", ref_o.wall_s, ref_o.steps, ref_o.rhs, ref_o.events,
            ref_o.sim_time_s, f_max, ref_o.rhs / (2.0 * f_max * ref_o.sim_time_s));
        dct_sim_result_destroy(ref);
    }
    if (out != stdout) {
        fclose(out);
    }
    return 0;
}
