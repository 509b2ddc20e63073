// SPDX-License-Identifier: MIT
/// The coordinated controller inside a run: its states in the integrator's layout, the
/// signals it reads from the state vector (speeds, applied pressures, the reported engine
/// torque: never the plant's constraint torques), the hydraulic dead time as a first-order
/// (Pade order 0) stage in closed loop (docs/effects.md), and the trace columns that make
/// the handover assertable on a trace.
#include <math.h>
#include <stdio.h>

#include "sim/sim_impl.h"

static bool pressure_clutch(const dct_model *m, int c)
{
    return m->clutches[c].actuation == DCT_ACTUATION_PRESSURE;
}

void dct_sim_layout_control(dct_sim *s, int *n)
{
    const dct_model *m = s->model;
    s->control_index = -1;
    for (int c = 0; c < DCT_MAX_CLUTCHES; ++c) {
        s->dead_index[c] = -1;
    }
    if (!(m->shift.present && m->shift.control == DCT_SHIFT_CONTROL_COORDINATED && !s->opt.replay)) {
        return;
    }
    s->control_index = *n;
    *n += DCT_CONTROL_STATES;
    if (s->plant.effects.hydraulic_dead_time_s > 0.0) {
        for (int c = 0; c < m->clutch_count; ++c) {
            if (pressure_clutch(m, c)) {
                s->dead_index[c] = (*n)++;
            }
        }
    }
}

void dct_sim_init_control(dct_sim *s, double *y)
{
    if (s->control_index < 0) {
        return;
    }
    const dct_model *m = s->model;
    y[s->control_index + DCT_CONTROL_FILTER_WHEEL] = m->vehicle_body >= 0 ? y[2 * m->vehicle_body + 1] : 0.0;
    y[s->control_index + DCT_CONTROL_FILTER_OFF_HUB] = y[2 * m->clutches[m->off_going_clutch].b + 1];
    y[s->control_index + DCT_CONTROL_INTEGRAL_OFF] = 0.0;
    y[s->control_index + DCT_CONTROL_INTEGRAL_ON] = 0.0;
    double cmd[DCT_MAX_CLUTCHES], eff[DCT_MAX_CLUTCHES];
    dct_control_pressures(m, &s->ctl, 0.0, cmd, eff); // before the command both modes agree
    for (int c = 0; c < m->clutch_count; ++c) {
        if (s->dead_index[c] >= 0) {
            y[s->dead_index[c]] = eff[c];
        }
    }
}

/// What the TCU reads at (t, y): sensor speeds (drum, hubs, wheels), applied pressures (actuator or dead-time
/// stage output; NAN with the ideal actuator), the reported engine torque, its own states.
static void fill_signals(const dct_sim *s, double t, const double *y, dct_control_signals *sig)
{
    const dct_model *m = s->model;
    const int clutch[2] = {m->off_going_clutch, m->on_coming_clutch};
    sig->time_s = t;
    sig->drum_speed_radps = y[2 * m->clutches[clutch[0]].a + 1];
    for (int role = 0; role < 2; ++role) {
        int c = clutch[role];
        sig->hub_speed_radps[role] = y[2 * m->clutches[c].b + 1];
        int k = s->plant.actuator_index[c];
        sig->pressure_bar[role] = k >= 0 ? y[k] : s->dead_index[c] >= 0 ? y[s->dead_index[c]] : NAN;
    }
    sig->wheel_speed_radps = m->vehicle_body >= 0 ? y[2 * m->vehicle_body + 1] : 0.0;
    sig->engine_torque_nm = s->plant.engine_torque_index >= 0 ? y[s->plant.engine_torque_index] : 0.0;
    for (int i = 0; i < DCT_CONTROL_STATES; ++i) {
        sig->state[i] = y[s->control_index + i];
    }
}

void dct_sim_coordinated_inputs(dct_sim *s, double t, const double *y)
{
    const dct_model *m = s->model;
    dct_plant_inputs *in = &s->in;
    dct_control_signals sig;
    fill_signals(s, t, y, &sig);
    dct_control_coordinated(m, &s->ctl, &sig, &s->est, in->pressure_cmd_bar, in->pressure_bar, s->control_rates);
    const dct_effects *fx = &s->plant.effects;
    in->lagged = fx->hydraulic_dead_time_s > 0.0 || fx->hydraulic_lag_s > 0.0;
    for (int c = 0; c < m->clutch_count; ++c) {
        s->dead_rates[c] = 0.0;
        int d = s->dead_index[c];
        in->actuator_target_bar[c] = d >= 0 ? y[d] : in->pressure_bar[c];
        if (d >= 0) {
            // A closed-loop command is not known in advance: the dead time as exp(-sT) ~ 1/(1 + sT).
            s->dead_rates[c] = (in->pressure_bar[c] - y[d]) / fx->hydraulic_dead_time_s;
        }
    }
}

void dct_sim_control_rates(const dct_sim *s, double *ydot)
{
    if (s->control_index < 0) {
        return;
    }
    for (int i = 0; i < DCT_CONTROL_STATES; ++i) {
        ydot[s->control_index + i] = s->control_rates[i];
    }
    for (int c = 0; c < s->model->clutch_count; ++c) {
        if (s->dead_index[c] >= 0) {
            ydot[s->dead_index[c]] = s->dead_rates[c];
        }
    }
}

int dct_sim_control_roots(dct_sim *s, const int *found, double t)
{
    if (s->control_index < 0) {
        return -1;
    }
    int event = -1;
    if (found[DCT_CONTROL_ROOT_HANDOVER] && s->ctl.phase == DCT_PHASE_TORQUE && isnan(s->ctl.t_handover_s)) {
        dct_control_handover(&s->ctl, s->model, t);
        event = DCT_PHASE_TORQUE;
    }
    if ((found[DCT_CONTROL_ROOT_ENGAGE] || found[DCT_CONTROL_ROOT_BAND]) && s->ctl.phase == DCT_PHASE_INERTIA) {
        dct_control_engage(&s->ctl, t, s->est.slip_radps[DCT_CONTROL_ON]);
        event = DCT_PHASE_MICROSLIP;
    }
    return event;
}

size_t dct_sim_extra_column_count(const dct_model *m)
{
    return (size_t)m->clutch_count + 3;
}

void dct_sim_extra_column_name(const dct_model *m, size_t i, char *buf, size_t size)
{
    static const char *const ctl[] = {"ctl_input_torque_est_nm", "ctl_oncoming_torque_est_nm", "ctl_slip_ref_rpm"};
    if (i < (size_t)m->clutch_count) {
        snprintf(buf, size, "%s_capacity_nm", m->clutches[i].name);
    } else {
        snprintf(buf, size, "%s", ctl[i - (size_t)m->clutch_count]);
    }
}

size_t dct_sim_extra_row(const dct_sim *s, double *row)
{
    const dct_model *m = s->model;
    size_t k = 0;
    for (int c = 0; c < m->clutch_count; ++c) {
        row[k++] = s->out.clutch_hold_nm[c];
    }
    if (s->control_index >= 0) {
        row[k++] = s->est.input_torque_law_nm;
        row[k++] = s->est.clutch_torque_nm[DCT_CONTROL_ON];
        row[k++] = s->est.slip_ref_radps * 30.0 / DCT_PI;
        return k;
    }
    // Paper mode: no filter states, so no input-torque estimate; the on-coming torque from
    // its applied pressure with the TCU's adapted coefficient.
    row[k++] = NAN;
    if (s->ctl.active && !s->opt.replay) {
        int on = m->on_coming_clutch;
        row[k++] = dct_control_torque_estimate(m, &s->ctl, DCT_CONTROL_ON, s->out.pressure_bar[on]);
    } else {
        row[k++] = NAN;
    }
    row[k++] = NAN;
    return k;
}
