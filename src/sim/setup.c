// SPDX-License-Identifier: MIT
/// One run's set-up: the simulation data, the state layout, the damping and lash scales, the
/// friction at the run's life point and law, the controller and a replay (docs/model.md).
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/sim_impl.h"

/// Records a failure: its status and a printf-formatted message.
dct_status dct_sim_fail(dct_sim_result *r, dct_status st, const char *fmt, ...)
{
    r->status = st;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->message, sizeof r->message, fmt, ap);
    va_end(ap);
    return st;
}

/// The run's friction law (--friction-law overrides every lining's; both laws share the
/// gradient at zero slip, so only the shape at high slip changes) and its record.
static void set_friction_law(dct_sim *s, dct_sim_result *r)
{
    static const char *const names[DCT_FRICTION_LAW_COUNT] = {"linear", "exponential", "constant"};
    for (int c = 0; c < s->model->clutch_count; ++c) {
        if (s->opt.friction_law < DCT_FRICTION_LAW_COUNT) {
            s->plant.friction[c].law = s->opt.friction_law;
        }
    }
    int fc = s->model->on_coming_clutch >= 0 ? s->model->on_coming_clutch : 0;
    unsigned law = s->model->clutch_count > 0 ? (unsigned)s->plant.friction[fc].law : DCT_FRICTION_LAW_COUNT;
    snprintf(r->friction_law, sizeof r->friction_law, "%s", law < DCT_FRICTION_LAW_COUNT ? names[law] : "");
}

/// The run's damping factor and lash factor (plant data; the shared model is never changed).
static dct_status set_damping_and_lash(dct_sim *s, dct_sim_result *r)
{
    double scale = s->opt.damping_scale;
    if (isnan(scale)) {
        // A problem built by hand, without the loader's default, has 0 here: its own values.
        scale = s->model->solver.damping_scale > 0.0 ? s->model->solver.damping_scale : 1.0;
    }
    if (!(scale >= 0.1 && scale <= 10.0)) {
        return dct_sim_fail(r, DCT_ERR_VALUE, "damping scale %g: expected a factor in [0.1, 10]", scale);
    }
    s->plant.damping_scale = scale;
    r->damping_scale = scale;
    // gear_backlash: a factor on the nominal lash; 0 in the effects = the nominal lash.
    s->plant.lash_scale = s->plant.effects.backlash_factor > 0.0 ? s->plant.effects.backlash_factor : 1.0;
    return DCT_OK;
}

/// Resolves the friction parameters for every clutch.
static dct_status setup_friction(dct_sim *s, dct_sim_result *r)
{
    for (int c = 0; c < s->model->clutch_count; ++c) {
        const dct_friction_def *fd = &s->model->frictions[s->model->clutches[c].friction];
        dct_status st = dct_friction_resolve(fd, s->opt.stage, s->opt.life_km, &s->plant.friction[c]);
        if (st != DCT_OK) {
            r->status = st;
            if (isnan(s->opt.life_km)) {
                snprintf(r->message, sizeof r->message, "friction '%s' has no life stage '%s'", fd->name,
                         s->opt.stage ? s->opt.stage : "(none)");
            } else {
                snprintf(r->message, sizeof r->message, "life %.6g km is not valid (expected a finite value >= 0)",
                         s->opt.life_km);
            }
            return st;
        }
    }
    set_friction_law(s, r);
    int fc = s->model->on_coming_clutch >= 0 ? s->model->on_coming_clutch : 0;
    if (s->model->clutch_count > 0) {
        r->mu_s = s->plant.friction[fc].mu_s;
        r->k_per_mps = s->plant.friction[fc].k_per_mps;
        r->mu_k = s->plant.friction[fc].mu_k;
        r->alpha_s_per_m = s->plant.friction[fc].alpha_s_per_m;
    }
    return DCT_OK;
}

static dct_status setup_controller(dct_sim *s, dct_sim_result *r)
{
    dct_controller *c = &s->ctl;
    dct_status st = dct_control_init(c, s->model, s->opt.rise_rate_bar_per_s, s->opt.max_pressure_bar, s->opt.replay,
                                     r->message, sizeof r->message);
    if (st != DCT_OK || !c->active) {
        r->status = st;
        return st;
    }
    r->rise_rate_bar_per_s = c->rise_rate_bar_per_s;
    r->max_pressure_bar = c->max_pressure_bar;
    dct_control_setup_coordinated(c, s->model, s->opt.tcu_model, &s->plant.friction[s->model->off_going_clutch],
                                  &s->plant.friction[s->model->on_coming_clutch]);
    const dct_model_clutch *on = &s->model->clutches[s->model->on_coming_clutch];
    const dct_friction_params *fp = &s->plant.friction[s->model->on_coming_clutch];
    r->micro_slip_threshold_nm = fp->peak * dct_friction_mu(fp, 0.0, NULL) *
                                 fmax(0.0, c->max_pressure_bar - on->kiss_point_bar) * 1e5 * on->piston_area_m2 *
                                 on->arm_m;
    return DCT_OK;
}

/// Checks a replay.
static dct_status setup_replay(dct_sim *s, dct_sim_result *r)
{
    const dct_replay *rp = s->opt.replay;
    if (!s->ctl.active || rp->sample_count < 2 || !rp->time_s) {
        r->status = DCT_ERR_VALUE;
        snprintf(r->message, sizeof r->message, "a replay needs a problem with a shift and at least 2 samples");
        return DCT_ERR_VALUE;
    }
    if (rp->time_s[0] != 0.0) {
        r->status = DCT_ERR_VALUE;
        snprintf(r->message, sizeof r->message, "a replay's time axis must start at 0 s (got %g s)", rp->time_s[0]);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

static void layout_state(dct_sim *s)
{
    const dct_model *m = s->model;
    int n = 2 * m->body_count;
    for (int i = 0; i < m->body_count; ++i) {
        s->plant.bearing_index[i] = -1;
        if (s->plant.full && m->bodies[i].mass_kg > 0.0) {
            s->plant.bearing_index[i] = n;
            n += 4;
        }
    }
    s->plant.engine_torque_index = -1;
    s->plant.pid_index = -1;
    s->plant.intervention_lag_index = -1;
    if (m->engine_body >= 0) {
        s->plant.engine_torque_index = n++;
        if (m->engine.intervention.enabled && m->shift.present) {
            s->plant.pid_index = n++;
        }
        // A late intervention (effect intervention_delay) lags the PID's or the open-loop reduction's torque.
        bool intervenes = m->engine.intervention.enabled || m->engine.torque_reduction.enabled;
        if (intervenes && m->shift.present && s->plant.effects.intervention_delay_s > 0.0) {
            s->plant.intervention_lag_index = n++;
        }
    }
    const dct_effects *fx = &s->plant.effects;
    s->plant.actuator_omega_radps = 0.0;
    s->plant.actuator_zeta = 1.0;
    if (fx->hydraulic_lag_s > 0.0 && fx->pressure_overshoot > 0.0) {
        // Second-order actuator with the given step overshoot: zeta from the overshoot,
        // natural frequency so that the response has the lag's time scale.
        double l = log(fx->pressure_overshoot);
        s->plant.actuator_zeta = -l / sqrt(DCT_PI * DCT_PI + l * l);
        s->plant.actuator_omega_radps = 1.0 / fx->hydraulic_lag_s;
    }
    // The piston path: off at 0 or NAN; one constant alone acts both ways.
    double fill = s->opt.piston_fill_s > 0.0 ? s->opt.piston_fill_s : 0.0;
    double release = s->opt.piston_release_s > 0.0 ? s->opt.piston_release_s : 0.0;
    s->plant.piston_fill_s = fill > 0.0 ? fill : release;
    s->plant.piston_release_s = release > 0.0 ? release : fill;
    for (int c = 0; c < m->clutch_count; ++c) {
        s->plant.actuator_index[c] = -1;
        s->plant.thermal_index[c] = -1;
        s->plant.piston_index[c] = -1;
        if (m->clutches[c].actuation != DCT_ACTUATION_PRESSURE) {
            continue;
        }
        if (s->plant.piston_fill_s > 0.0 && m->shift.present) {
            s->plant.piston_index[c] = n++;
        }
        if (fx->hydraulic_lag_s > 0.0) {
            s->plant.actuator_index[c] = n;
            n += s->plant.actuator_omega_radps > 0.0 ? 2 : 1;
        }
        if (fx->thermal_dmu_per_k != 0.0) {
            s->plant.thermal_index[c] = n++;
        }
    }
    dct_sim_layout_control(s, &n);
    s->plant.n_state = n;
    s->n_quad = DCT_Q_FRICTION0 + m->clutch_count;
}

/// The state must fit the fixed scratch arrays of dct_sim.
static bool state_fits(const dct_sim *s)
{
    return s->plant.n_state <= DCT_MAX_STATE;
}

/// Allocates the simulation data and resolves friction, controller and replay.
/// On failure nothing is left allocated.
dct_status dct_sim_create(const dct_model *model, const dct_run_options *options, dct_sim_result *r, dct_sim **out)
{
    dct_sim *s = calloc(1, sizeof *s);
    if (!s) {
        return dct_sim_fail(r, DCT_ERR_NOMEM, "out of memory");
    }
    s->model = model;
    s->opt = *options;
    s->plant.full = options->fidelity == DCT_FIDELITY_FULL;
    s->plant.friction_mode = options->friction_mode;
    s->plant.regularisation_radps = options->regularisation_radps;
    // The model's effects (the problem file's) with the run's on top (dct_model_run_effects).
    char why[sizeof r->message - 64];
    if (dct_model_run_effects(model, &options->effects, &s->plant.effects, why, sizeof why) != DCT_OK) {
        free(s);
        return dct_sim_fail(r, DCT_ERR_VALUE, "the run's effects: %s", why);
    }
    layout_state(s);
    if (!state_fits(s)) {
        int n_state = s->plant.n_state;
        free(s);
        return dct_sim_fail(r, DCT_ERR_VALUE, "the model has %d states, at most %d are supported", n_state,
                            DCT_MAX_STATE);
    }
    dct_status st = set_damping_and_lash(s, r);
    if (st == DCT_OK && !(s->plant.piston_fill_s <= 0.1 && s->plant.piston_release_s <= 0.1)) {
        st =
            dct_sim_fail(r, DCT_ERR_VALUE, "piston path %g s fill, %g s release: expected time constants in [0, 0.1] s",
                         options->piston_fill_s, options->piston_release_s);
    }
    if (st == DCT_OK) st = setup_friction(s, r);
    if (st == DCT_OK) st = setup_controller(s, r);
    if (st == DCT_OK && options->replay) {
        st = setup_replay(s, r);
    }
    if (st != DCT_OK) {
        free(s);
        return st;
    }
    *out = s;
    return DCT_OK;
}
