// SPDX-License-Identifier: MIT
/// One evaluation of the plant inside a run: the controller's inputs at (t, y), then the
/// model's right-hand side on the run's plant data, with the last evaluation kept for reuse.
#include <string.h>

#include "dctcal/signal.h"
#include "sim/sim_impl.h"

/// What the controller (or the recording) feeds the plant at (t, y).
static void plant_inputs(dct_sim *s, double t, const double *y)
{
    const dct_model *m = s->model;
    dct_plant_inputs *in = &s->in;
    in->controlled = s->ctl.active;
    in->lagged = false;
    if (s->ctl.active && s->ctl.coordinated) {
        dct_sim_coordinated_inputs(s, t, y);
    } else if (s->ctl.active) {
        dct_control_pressures(m, &s->ctl, t, in->pressure_cmd_bar, in->pressure_bar);
        const dct_effects *fx = &s->plant.effects;
        if (fx->hydraulic_dead_time_s > 0.0 || fx->hydraulic_lag_s > 0.0) {
            // The lagged actuators follow the profile a dead time late.
            double cmd_delayed[DCT_MAX_CLUTCHES];
            dct_control_pressures(m, &s->ctl, t - fx->hydraulic_dead_time_s, cmd_delayed, in->actuator_target_bar);
            in->lagged = true;
        }
    }
    in->throttle = s->ctl.active ? s->ctl.throttle : 0.0;
    const dct_replay *rp = s->opt.replay;
    in->engine_torque_replayed = rp && rp->engine_torque_nm;
    if (in->engine_torque_replayed) {
        in->engine_torque_replayed_nm = dct_interp1(rp->time_s, rp->engine_torque_nm, rp->sample_count, t);
    }
    in->torque_reduction = 0.0;
    if (m->engine_body >= 0 && s->ctl.active && !in->engine_torque_replayed) {
        in->torque_reduction = dct_control_torque_reduction(m, &s->ctl, t);
    }
    in->intervene = m->engine_body >= 0 && s->plant.pid_index >= 0 && dct_control_intervenes(&s->ctl) &&
                    !in->engine_torque_replayed;
    if (in->intervene) {
        int on_hub = m->clutches[m->on_coming_clutch].b;
        dct_control_speed_reference(m, &s->ctl, t, y[2 * on_hub + 1], &in->speed_ref_radps, &in->speed_ref_rate_radps2);
    }
}

int dct_sim_eval(dct_sim *s, double t, const double *y, double *ydot)
{
    s->cache_valid = false;
    plant_inputs(s, t, y);
    if (ydot) {
        dct_sim_control_rates(s, ydot); // the plant leaves the controller's states alone
    }
    return dct_plant_eval(s->model, &s->plant, &s->in, t, y, ydot, &s->out);
}

int dct_sim_eval_cached(dct_sim *s, double t, const double *y, double *ydot)
{
    size_t bytes = (size_t)s->plant.n_state * sizeof(double);
    if (s->cache_valid && t == s->cache_t && memcmp(y, s->cache_y, bytes) == 0) {
        if (ydot) {
            memcpy(ydot, s->cache_ydot, bytes);
        }
        return 0;
    }
    // The derivative is computed even when only the outputs are asked for (root and
    // quadrature functions): an explicit Runge-Kutta step's first stage comes right after
    // the root functions at the same state, and the derivative is a small part of the cost.
    int rc = dct_sim_eval(s, t, y, s->cache_ydot);
    if (rc == 0) {
        s->cache_valid = true;
        s->cache_t = t;
        memcpy(s->cache_y, y, bytes);
        if (ydot) {
            memcpy(ydot, s->cache_ydot, bytes);
        }
    }
    return rc;
}
