// SPDX-License-Identifier: MIT
/// Shift controller: the state machine of section 2.6 and the pressure profiles of
/// Fig. 12 (docs/model.md, "Shift control").
///
/// Off-going: holding pressure before the command; at the command it steps down to
/// the pressure that holds off_going_step_margin x the torque it carries, holds it
/// while the on-coming fills, then releases at the release rate to 0.
/// On-coming: fill pulse (commanded fill pressure, no clamp force until the chamber is
/// full), then from the kiss point a ramp at the rise rate up to the maximum pressure,
/// which it holds. The actuator is ideal, as in the paper (assumption 2 of 2.5).
#include <math.h>

#include "dctcal/signal.h"
#include "sim/sim_impl.h"

/// Linear interpolation of a recorded series, held at the ends.
static double replay_at(const dct_replay *rp, const double *v, double t)
{
    return dct_interp1(rp->time_s, v, rp->sample_count, t);
}

void dct_control_pressures(const dct_sim *s, double t, double *cmd, double *eff)
{
    const dct_controller *c = &s->ctl;
    const dct_model *m = s->model;
    for (int k = 0; k < m->clutch_count; ++k) {
        cmd[k] = 0.0;
        eff[k] = 0.0;
    }
    const dct_replay *rp = s->opt.replay;
    if (rp) {
        // Recorded commands; the on-coming chamber still fills before it can press.
        for (int k = 0; k < m->clutch_count && k < DCT_MAX_REPLAY_CLUTCHES; ++k) {
            if (rp->pressure_cmd_bar[k]) {
                cmd[k] = eff[k] = replay_at(rp, rp->pressure_cmd_bar[k], t);
            }
        }
        if (t >= c->t_command_s && t < c->t_fill_end_s) {
            eff[m->on_coming_clutch] = 0.0;
        }
        return;
    }
    int off = m->off_going_clutch, on = m->on_coming_clutch;
    if (!(t >= c->t_command_s)) { // also true while t_command is NAN
        cmd[off] = eff[off] = c->holding_pressure_bar;
        return;
    }
    double kiss_on = m->clutches[on].kiss_point_bar;
    if (t < c->t_fill_end_s) {
        cmd[off] = eff[off] = c->off_step_bar;
        cmd[on] = c->fill_pressure_bar;
        eff[on] = 0.0;
        return;
    }
    double dt = t - c->t_fill_end_s;
    double p_off = c->off_step_bar - c->release_rate_bar_per_s * dt;
    cmd[off] = eff[off] = p_off > 0.0 ? p_off : 0.0;
    double p_on = kiss_on + c->rise_rate_bar_per_s * dt;
    cmd[on] = eff[on] = p_on < c->max_pressure_bar ? p_on : c->max_pressure_bar;
}

void dct_control_command(dct_sim *s, double t, double off_going_torque_nm)
{
    dct_controller *c = &s->ctl;
    const dct_model *m = s->model;
    const dct_model_clutch *off = &m->clutches[m->off_going_clutch];
    const dct_model_clutch *on = &m->clutches[m->on_coming_clutch];
    const dct_friction_params *fp = &s->friction[m->off_going_clutch];
    c->t_command_s = t;
    c->t_fill_end_s = t + c->fill_time_s;
    // Pressure that just holds the carried torque, times the margin, never above holding.
    double capacity_per_bar = fp->peak * dct_friction_mu(fp, 0.0, NULL) * 1e5 * off->piston_area_m2 * off->arm_m;
    double p = off->kiss_point_bar + s->problem->shift->off_going_step_margin * fabs(off_going_torque_nm) / capacity_per_bar;
    c->off_step_bar = p < c->holding_pressure_bar ? p : c->holding_pressure_bar;
    c->t_inertia_s = c->t_fill_end_s + (c->off_step_bar - off->kiss_point_bar) / c->release_rate_bar_per_s;
    c->t_off_zero_s = c->t_fill_end_s + c->off_step_bar / c->release_rate_bar_per_s;
    c->t_ramp_end_s = c->t_fill_end_s + (c->max_pressure_bar - on->kiss_point_bar) / c->rise_rate_bar_per_s;
    c->phase = DCT_PHASE_FILL;
}

double dct_control_next_breakpoint(const dct_sim *s, double t)
{
    const dct_controller *c = &s->ctl;
    double next = INFINITY;
    double times[4] = {c->t_fill_end_s, c->t_inertia_s, c->t_off_zero_s, c->t_ramp_end_s};
    for (int i = 0; i < 4; ++i) {
        if (times[i] > t && times[i] < next) { // NAN compares false
            next = times[i];
        }
    }
    return next;
}

void dct_control_update_phase(dct_sim *s, double t, double engine_speed_radps)
{
    dct_controller *c = &s->ctl;
    if (!c->active || c->phase == DCT_PHASE_AFTER || c->phase == DCT_PHASE_BEFORE) {
        return;
    }
    if (t >= c->t_inertia_s) {
        if (c->phase != DCT_PHASE_INERTIA) {
            c->engine_speed_at_inertia_radps = engine_speed_radps;
        }
        c->phase = DCT_PHASE_INERTIA;
    } else if (t >= c->t_fill_end_s) {
        c->phase = DCT_PHASE_TORQUE;
    }
}
