// SPDX-License-Identifier: MIT
/// The full-fidelity initial state (src/sim/init.c, docs/model.md "Initial state") from part to
/// full load: copies of the default problem at throttle 0.2 ... 1.0. The preload used to fail
/// at 0.75, 0.8 and 1.0 ("singular"/"did not converge"): with the vehicle's angle held, the mesh
/// phases turned with the half shafts' twist, and at high load the stiffness ripple k(phase) d^2/2
/// out-curved the half shafts (folds in the static equations).
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "sim/sim_impl.h"
#include "sim_fixture.h"

static char dir[64];

/// Writes problems/sedan_dct6.yaml with the line "  throttle: 0.4" replaced; returns the path.
static const char *write_copy(double throttle, char *path, size_t size)
{
    FILE *in = fopen("problems/sedan_dct6.yaml", "r");
    snprintf(path, size, "%s/throttle_%g.yaml", dir, throttle);
    FILE *out = fopen(path, "w");
    if (!in || !out) {
        fprintf(stderr, "cannot copy the default problem to %s\n", path);
        exit(2);
    }
    char line[1024];
    int replaced = 0;
    while (fgets(line, sizeof line, in)) {
        if (strcmp(line, "  throttle: 0.4\n") == 0) {
            fprintf(out, "  throttle: %.17g\n", throttle);
            ++replaced;
        } else {
            fputs(line, out);
        }
    }
    fclose(in);
    fclose(out);
    if (replaced != 1) {
        fprintf(stderr, "the default problem has %d lines '  throttle: 0.4'\n", replaced);
        exit(2);
    }
    return path;
}

/// The state dct_init_state gives is a rigid-body motion in the model's own equations: every
/// body that turns with the vehicle accelerates at ratio_i * alpha and every bearing is at rest
/// in equilibrium, to the preload's convergence definition (largest residual below 1e-7 of the
/// largest rigid-body acceleration + 1e-9, init.c); the vehicle is at angle 0 to the rigid
/// offset's definition (the fastest mesh phase within 1e-6 rad).
static void initial_state_should_be_a_rigid_body_motion(const dct_model *m, double throttle)
{
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FULL;
    opt.record_trace = false;
    dct_sim_result *r = dct_sim_result_create();
    dct_sim *s = NULL;
    CHECK(dct_sim_create(m, &opt, r, &s) == DCT_OK);
    if (!s) {
        dct_sim_result_destroy(r);
        return;
    }
    static double y[DCT_MAX_STATE], ydot[DCT_MAX_STATE];
    memset(y, 0, sizeof y);
    char msg[400] = "";
    dct_status st = dct_init_state(s, y, msg, sizeof msg);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "throttle %g: %s\n", throttle, msg);
    }
    CHECK(dct_sim_eval(s, 0.0, y, ydot) == 0);
    double ratio[DCT_MAX_BODIES];
    dct_model_kinematic_ratios(m, 1u << m->off_going_clutch, m->vehicle_body, ratio);
    double alpha = s->preload_alpha, scale = 1e-9, worst = 0.0, phase_rate = 0.0;
    for (int i = 0; i < m->body_count; ++i) {
        if (!isnan(ratio[i])) {
            scale = fmax(scale, fabs(ratio[i] * alpha));
        }
    }
    for (int i = 0; i < m->body_count; ++i) {
        if (!isnan(ratio[i])) {
            worst = fmax(worst, fabs(s->out.accel[i] - ratio[i] * alpha));
        }
        int k = s->plant.bearing_index[i];
        if (k >= 0) {
            worst = fmax(worst, fmax(fabs(ydot[k + 2]), fabs(ydot[k + 3])));
            CHECK(y[k + 2] == 0.0 && y[k + 3] == 0.0); // bearings at rest
        }
    }
    for (int k = 0; k < m->mesh_count; ++k) {
        double rk = fabs(ratio[m->meshes[k].a]);
        phase_rate = fmax(phase_rate, isnan(rk) ? 0.0 : rk * m->meshes[k].teeth_a);
    }
    double veh_angle = y[2 * m->vehicle_body];
    printf("throttle %.2f: alpha %.4f rad/s^2, largest residual %.3g rad/s^2 (bound %.3g), vehicle angle %.2g rad\n",
           throttle, alpha, worst, 1e-7 * scale + 1e-9, veh_angle);
    CHECK(alpha > 0.0); // the car accelerates in the old gear
    CHECK(worst < 1e-7 * scale + 1e-9);
    CHECK(fabs(veh_angle) * phase_rate < 1e-6);
    free(s);
    dct_sim_result_destroy(r);
}

/// The run starts, and its spring energy at t = 0 is the static preload's: no transient has cost
/// speed before the command (t_command = the settle time, as test_energy asks at throttle 0.4),
/// and it does not depend on the damping (relative speeds are 0 in a rigid-body motion).
static double start_energy(const char *path, double damping_scale)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FULL;
    opt.damping_scale = damping_scale;
    opt.record_trace = false;
    dct_status st = fixture_run(&f, path, &opt);
    CHECK(st == DCT_OK);
    double e = f.result->energy.potential_start_j;
    CHECK(fabs(f.result->t_command_s - f.model->shift.settle_time_s) < 0.01);
    fixture_free(&f);
    return e;
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/dctcal_preload_XXXXXX");
    if (!mkdtemp(dir)) {
        return 2;
    }
    const double throttles[] = {0.2, 0.5, 0.75, 0.8, 1.0};
    double last_energy = 0.0;
    for (size_t t = 0; t < sizeof throttles / sizeof throttles[0]; ++t) {
        char path[128];
        write_copy(throttles[t], path, sizeof path);
        fixture f = {0};
        dct_problem_error err;
        if (dct_problem_load(path, &f.problem, &err) != DCT_OK) {
            fprintf(stderr, "%s\n", err.message);
            return 2;
        }
        f.model = dct_model_create(f.problem, NULL, 0);
        CHECK(f.model != NULL);
        if (f.model) {
            initial_state_should_be_a_rigid_body_motion(f.model, throttles[t]);
        }
        fixture_free(&f);
        double e1 = start_energy(path, NAN), e5 = start_energy(path, 5.0);
        printf("throttle %.2f: spring energy at t = 0 %.4f J (damping x5: %.4f J)\n", throttles[t], e1, e5);
        CHECK(fabs(e5 - e1) < 1e-3 * e1);
        CHECK(e1 > last_energy); // a larger engine torque winds the springs up further
        last_energy = e1;
        remove(path);
    }
    rmdir(dir);
    return check_report("test_preload");
}
