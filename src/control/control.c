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
/// A vehicle's own TCU (docs/problem-format.md) may release from the holding pressure (no
/// step), start the release at another delay after the command, end the fill pulse before the
/// chamber is full (the command sits at the kiss point until then), and take engine torque off
/// open loop; the defaults give the paper's profile above.
#include "dctcal/control.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dctcal/interp.h"

/// Linear interpolation of a recorded series, held at the ends.
static double replay_at(const dct_replay *rp, const double *v, double t)
{
    return dct_interp1(rp->time_s, v, rp->sample_count, t);
}

/// Checks that a control value lies inside the problem's range; writes the message if not.
static bool in_range(const char *what, const char *unit, double v, const dct_control_range *range, char *msg,
                     size_t msg_size)
{
    if (v >= range->min && v <= range->max) {
        return true;
    }
    snprintf(msg, msg_size, "%s %.6g %s is outside the problem's range [%g, %g]", what, v, unit, range->min,
             range->max);
    return false;
}

dct_status dct_control_init(dct_controller *c, const dct_model *m, double rise_rate_bar_per_s, double max_pressure_bar,
                            const dct_replay *replay, char *msg, size_t msg_size)
{
    memset(c, 0, sizeof *c);
    c->t_command_s = c->t_fill_end_s = c->t_inertia_s = c->t_off_zero_s = c->t_ramp_end_s = c->t_sync_s = NAN;
    c->t_handover_s = c->t_engage_s = c->engage_slip_radps = NAN;
    c->replay = replay;
    const dct_model_shift *sh = &m->shift;
    if (!sh->present) {
        return DCT_OK;
    }
    c->active = true;
    c->phase = DCT_PHASE_BEFORE;
    c->throttle = sh->throttle;
    c->upshift_speed_mps = sh->upshift_speed_mps;
    c->rise_rate_bar_per_s = isnan(rise_rate_bar_per_s) ? sh->rise_rate_bar_per_s.nominal : rise_rate_bar_per_s;
    c->max_pressure_bar = isnan(max_pressure_bar) ? sh->max_pressure_bar.nominal : max_pressure_bar;
    if (!in_range("rise rate", "bar/s", c->rise_rate_bar_per_s, &sh->rise_rate_bar_per_s, msg, msg_size) ||
        !in_range("max pressure", "bar", c->max_pressure_bar, &sh->max_pressure_bar, msg, msg_size)) {
        return DCT_ERR_VALUE;
    }
    c->holding_pressure_bar = sh->holding_pressure_bar;
    c->release_rate_bar_per_s = sh->off_going_release_rate_bar_per_s;
    c->fill_pressure_bar = sh->fill_pressure_bar;
    c->fill_time_s = sh->fill_time_s;
    c->fill_pulse_time_s = sh->fill_pulse_time_s;
    c->off_going_step = sh->off_going_step;
    c->release_delay_s = sh->off_going_release_delay_s;
    c->t_pulse_end_s = c->t_release_s = c->t_reduction_s = NAN;
    c->intervention = m->engine_body >= 0 && m->engine.intervention.enabled;
    c->reduction = m->engine_body >= 0 && m->engine.torque_reduction.enabled;
    c->restore_time_s = m->engine.torque_reduction.restore_time_s;
    return DCT_OK;
}

void dct_control_pressures(const dct_model *m, const dct_controller *c, double t, double *cmd, double *eff)
{
    for (int k = 0; k < m->clutch_count; ++k) {
        cmd[k] = 0.0;
        eff[k] = 0.0;
    }
    const dct_replay *rp = c->replay;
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
    double p_off = c->off_step_bar;
    if (t >= c->t_release_s) {
        p_off = c->off_step_bar - c->release_rate_bar_per_s * (t - c->t_release_s);
    }
    cmd[off] = eff[off] = p_off > 0.0 ? p_off : 0.0;
    if (t < c->t_fill_end_s) {
        cmd[on] = t < c->t_pulse_end_s ? c->fill_pressure_bar : kiss_on;
        eff[on] = 0.0;
        return;
    }
    double dt = t - c->t_fill_end_s;
    double p_on = kiss_on + c->rise_rate_bar_per_s * dt;
    cmd[on] = eff[on] = p_on < c->max_pressure_bar ? p_on : c->max_pressure_bar;
}

void dct_control_command(const dct_model *m, dct_controller *c, const dct_friction_params *fp, double t,
                         double off_going_torque_nm)
{
    const dct_model_clutch *off = &m->clutches[m->off_going_clutch];
    const dct_model_clutch *on = &m->clutches[m->on_coming_clutch];
    c->t_command_s = t;
    c->t_fill_end_s = t + c->fill_time_s;
    c->t_pulse_end_s = t + c->fill_pulse_time_s;
    c->t_release_s = t + c->release_delay_s;
    if (c->reduction) {
        c->t_reduction_s = t + m->engine.torque_reduction.delay_s;
    }
    // Pressure that just holds the carried torque, times the margin, never above holding.
    double capacity_per_bar = fp->peak * dct_friction_mu(fp, 0.0, NULL) * 1e5 * off->piston_area_m2 * off->arm_m;
    double p = off->kiss_point_bar + m->shift.off_going_step_margin * fabs(off_going_torque_nm) / capacity_per_bar;
    c->off_step_bar = p < c->holding_pressure_bar && c->off_going_step ? p : c->holding_pressure_bar;
    c->t_inertia_s = c->t_release_s + (c->off_step_bar - off->kiss_point_bar) / c->release_rate_bar_per_s;
    c->t_off_zero_s = c->t_release_s + c->off_step_bar / c->release_rate_bar_per_s;
    c->t_ramp_end_s = c->t_fill_end_s + (c->max_pressure_bar - on->kiss_point_bar) / c->rise_rate_bar_per_s;
    c->phase = DCT_PHASE_FILL;
}

double dct_control_next_breakpoint(const dct_controller *c, double t)
{
    double next = INFINITY;
    // The reduction's restore ends restore_time_s after the synchronisation (NAN until then).
    double t_restored = c->reduction ? c->t_sync_s + c->restore_time_s : NAN;
    double times[8] = {c->t_fill_end_s,  c->t_inertia_s, c->t_off_zero_s,  c->t_ramp_end_s,
                       c->t_pulse_end_s, c->t_release_s, c->t_reduction_s, t_restored};
    for (int i = 0; i < 8; ++i) {
        if (times[i] > t && times[i] < next) { // NAN compares false
            next = times[i];
        }
    }
    return next;
}

void dct_control_update_phase(dct_controller *c, double t, double engine_speed_radps)
{
    if (!c->active || c->phase == DCT_PHASE_AFTER || c->phase == DCT_PHASE_BEFORE || c->phase == DCT_PHASE_MICROSLIP) {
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

bool dct_control_intervenes(const dct_controller *c)
{
    return c->intervention && c->phase == DCT_PHASE_INERTIA;
}

double dct_control_torque_reduction(const dct_model *m, const dct_controller *c, double t)
{
    if (!c->reduction || !(t >= c->t_reduction_s)) {
        return 0.0;
    }
    const dct_torque_reduction_def *r = &m->engine.torque_reduction;
    if (isnan(c->t_sync_s)) {
        return r->fraction;
    }
    if (c->t_reduction_s >= c->t_sync_s) {
        return 0.0; // synchronised before the reduction was due
    }
    double since_s = t - c->t_sync_s;
    if (since_s < 0.0) {
        return r->fraction;
    }
    return since_s < r->restore_time_s ? r->fraction * (1.0 - since_s / r->restore_time_s) : 0.0;
}

void dct_control_speed_reference(const dct_model *m, const dct_controller *c, double t, double w_target, double *w_ref,
                                 double *dw_ref)
{
    const dct_intervention_def *pid = &m->engine.intervention;
    double frac = (t - c->t_inertia_s) / pid->sync_time_s;
    if (frac < 1.0) {
        *w_ref = c->engine_speed_at_inertia_radps + (w_target - c->engine_speed_at_inertia_radps) * frac;
        *dw_ref = (w_target - c->engine_speed_at_inertia_radps) / pid->sync_time_s;
    } else {
        *w_ref = w_target;
        *dw_ref = 0.0;
    }
}
