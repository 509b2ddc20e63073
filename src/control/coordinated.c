// SPDX-License-Identifier: MIT
/// The coordinated shift control (docs/model.md "Coordinated handover" and "Micro-slip end
/// state"; paper section 2.7 and 2.9): a torque-phase handover in which the off-going
/// capacity follows the estimated input torque minus the on-coming torque (feed-forward plus
/// a PI on clamp force against flare), then a micro-slip end state in which a slip loop
/// (torque feed-forward plus a PI on clamp force) holds the on-coming slip on an analytic
/// reference, its pressure capped by the calibrated maximum pressure.
///
/// The controller reads signals only (dct_control_signals): speeds, applied pressures, the
/// reported engine torque, its own states and the nominal parameters. It never reads the
/// plant's constraint torques or an effect-perturbed parameter.
#include <math.h>

#include "dctcal/control.h"

static const double RPM_TO_RADPS = 3.14159265358979323846 / 30.0;

/// Drum-side inertia: the bodies reachable from the drum through shafts alone (no clutch,
/// no mesh). The damper is rigid at the loop bandwidth (16-20 Hz against 1.9 Hz).
static double drum_side_inertia(const dct_model *m, int drum)
{
    bool seen[DCT_PROBLEM_MAX_BODIES] = {false};
    int stack[DCT_PROBLEM_MAX_BODIES], n = 0;
    double j = 0.0;
    stack[n++] = drum;
    seen[drum] = true;
    while (n > 0) {
        int b = stack[--n];
        j += m->bodies[b].inertia_kgm2;
        for (int k = 0; k < m->shaft_count; ++k) {
            int other = m->shafts[k].a == b ? m->shafts[k].b : m->shafts[k].b == b ? m->shafts[k].a : -1;
            if (other >= 0 && !seen[other]) {
                seen[other] = true;
                stack[n++] = other;
            }
        }
    }
    return j;
}

static int clutch_of(const dct_model *m, int role)
{
    return role == DCT_CONTROL_OFF ? m->off_going_clutch : m->on_coming_clutch;
}

/// Clamp force per bar above the kiss point (N/bar).
static double force_per_bar(const dct_model *m, int role)
{
    return 1e5 * m->clutches[clutch_of(m, role)].piston_area_m2;
}

void dct_control_setup_coordinated(dct_controller *c, const dct_model *m, const dct_model *nominal,
                                   const dct_friction_params *off_going, const dct_friction_params *on_coming)
{
    c->coordinated = c->active && !c->replay && m->shift.control == DCT_SHIFT_CONTROL_COORDINATED;
    c->t_handover_s = c->t_engage_s = c->engage_slip_radps = NAN;
    // The TCU's friction knowledge: the coefficient at lock-up that its adaptation learns over
    // life (touch point and friction coefficient adaptation), not the slip curve: mu^ is
    // constant, so the feed-forward sees neither the gradient nor the fall at high slip, and
    // the PI absorbs the difference. Also in paper mode: the trace's torque estimate.
    c->mu_hat[DCT_CONTROL_OFF] = dct_friction_mu(off_going, 0.0, NULL);
    c->mu_hat[DCT_CONTROL_ON] = dct_friction_mu(on_coming, 0.0, NULL);
    c->peak[DCT_CONTROL_OFF] = off_going->peak;
    c->peak[DCT_CONTROL_ON] = on_coming->peak;
    if (!c->coordinated) {
        return;
    }
    const dct_slip_control_def *sc = &m->shift.slip_control;
    // The inertia the TCU was calibrated with: the nominal car's, not a perturbed plant's.
    const dct_model *tcu = nominal ? nominal : m;
    c->j_in_kgm2 = drum_side_inertia(tcu, tcu->clutches[tcu->off_going_clutch].a);
    double w_c = sc->crossover_radps;
    double t_i = 4.0 / w_c; // PI corner a factor 4 under the crossover: 14 deg of phase at w_c
    for (int role = 0; role < 2; ++role) {
        // The off-going is held locked, its capacity is the break-away one; the on-coming slips.
        double mu = c->mu_hat[role] * (role == DCT_CONTROL_OFF ? c->peak[role] : 1.0);
        c->gain_b_nm_per_n[role] = mu * m->clutches[clutch_of(m, role)].arm_m;
        // Rigid drum side: J_in ds/dt = T_in - b F, so the loop crosses over at w_c with K_p = J_in w_c / b.
        c->kp_n_per_radps[role] = c->j_in_kgm2 * w_c / c->gain_b_nm_per_n[role];
        c->ki_n_per_rad[role] = c->kp_n_per_radps[role] / t_i;
    }
    c->tracking_time_s = 0.5 * t_i;
    c->filter_s = sc->accel_filter_s;
    c->target_radps = sc->target_rpm * RPM_TO_RADPS;
    c->band_radps = sc->band_rpm * RPM_TO_RADPS;
    c->approach_s = sc->approach_time_s;
}

double dct_control_torque_estimate(const dct_model *m, const dct_controller *c, int role, double pressure_bar)
{
    const dct_model_clutch *cl = &m->clutches[clutch_of(m, role)];
    return c->mu_hat[role] * fmax(0.0, pressure_bar - cl->kiss_point_bar) * force_per_bar(m, role) * cl->arm_m;
}

/// The slip reference of the micro-slip phase: s* + (s_e - s*) exp(-(t - t_e) / tau_r).
static void slip_reference(const dct_controller *c, double t, double *ref, double *rate)
{
    if (isnan(c->t_engage_s)) {
        *ref = *rate = NAN;
        return;
    }
    double decay = exp(-(t - c->t_engage_s) / c->approach_s);
    double excess = c->engage_slip_radps - c->target_radps;
    *ref = c->target_radps + excess * decay;
    *rate = -excess / c->approach_s * decay;
}

void dct_control_estimate(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                          dct_control_estimates *est)
{
    est->wheel_accel_radps2 = (sig->wheel_speed_radps - sig->state[DCT_CONTROL_FILTER_WHEEL]) / c->filter_s;
    est->off_hub_accel_radps2 =
        (sig->hub_speed_radps[DCT_CONTROL_OFF] - sig->state[DCT_CONTROL_FILTER_OFF_HUB]) / c->filter_s;
    for (int role = 0; role < 2; ++role) {
        est->slip_radps[role] = sig->drum_speed_radps - sig->hub_speed_radps[role];
        // Off-going: its own hub's acceleration, so the locked clutch's load includes the
        // shuffle the handover excites (not the drum's: in a flare that would close a loop of
        // gain 1 + m > 1). On-coming: the car's, so the slip loop absorbs the shuffle instead
        // of passing it on (docs/model.md).
        double accel =
            role == DCT_CONTROL_OFF ? est->off_hub_accel_radps2 : m->new_gear_ratio * est->wheel_accel_radps2;
        est->input_torque_nm[role] = sig->engine_torque_nm - c->j_in_kgm2 * accel;
        double p = sig->pressure_bar[role];
        est->clutch_torque_nm[role] = isnan(p) ? NAN : dct_control_torque_estimate(m, c, role, p);
    }
    bool off_open = sig->time_s >= c->t_inertia_s; // NAN compares false: not open yet
    est->input_torque_law_nm = est->input_torque_nm[off_open ? DCT_CONTROL_ON : DCT_CONTROL_OFF];
    est->slip_decel_radps2 =
        (est->clutch_torque_nm[DCT_CONTROL_ON] - est->input_torque_nm[DCT_CONTROL_ON]) / c->j_in_kgm2;
    slip_reference(c, sig->time_s, &est->slip_ref_radps, &est->slip_ref_rate_radps2);
}

/// A PI on clamp force around the feed-forward force, its pressure clamped to [0, cap], with
/// back-calculation anti-windup: dz/dt = e + (u_sat - u_raw) / (K_i T_t). Returns the pressure.
static double pi_on_force(const dct_model *m, const dct_controller *c, int role, double force_ff_n, double err_radps,
                          double integral_rad, double cap_bar, double *integral_rate)
{
    double kiss = m->clutches[clutch_of(m, role)].kiss_point_bar;
    double per_bar = force_per_bar(m, role);
    double u_raw = force_ff_n + c->kp_n_per_radps[role] * err_radps + c->ki_n_per_rad[role] * integral_rad;
    double p = kiss + u_raw / per_bar;
    p = p < 0.0 ? 0.0 : p > cap_bar ? cap_bar : p;
    double u_sat = (p - kiss) * per_bar;
    *integral_rate = err_radps + (u_sat - u_raw) / (c->ki_n_per_rad[role] * c->tracking_time_s);
    return p;
}

/// On-coming: fill pulse, ramp at the rise rate up to the maximum pressure (open loop, the
/// calibrated knobs), and from the engagement the slip loop capped at the maximum pressure.
static void oncoming_law(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                         const dct_control_estimates *est, double *cmd, double *eff, double *rate)
{
    double t = sig->time_s;
    *rate = 0.0;
    if (!(t >= c->t_command_s)) {
        *cmd = *eff = 0.0;
        return;
    }
    if (t < c->t_fill_end_s) {
        *cmd = c->fill_pressure_bar;
        *eff = 0.0;
        return;
    }
    if (isnan(c->t_engage_s)) {
        double p = m->clutches[m->on_coming_clutch].kiss_point_bar + c->rise_rate_bar_per_s * (t - c->t_fill_end_s);
        *cmd = *eff = p < c->max_pressure_bar ? p : c->max_pressure_bar;
        return;
    }
    // J_in (ds/dt + a_hub) = T_e - T_on: the torque that makes the slip follow the reference.
    double torque_ff = est->input_torque_nm[DCT_CONTROL_ON] - c->j_in_kgm2 * est->slip_ref_rate_radps2;
    double s = est->slip_radps[DCT_CONTROL_ON];
    const dct_model_clutch *cl = &m->clutches[m->on_coming_clutch];
    double force_ff = torque_ff / (c->mu_hat[DCT_CONTROL_ON] * cl->arm_m);
    double err = s - est->slip_ref_radps;
    *cmd = *eff = pi_on_force(m, c, DCT_CONTROL_ON, force_ff, err, sig->state[DCT_CONTROL_INTEGRAL_ON],
                              c->max_pressure_bar, rate);
    // Conditional integration during the landing: there an error beyond half the band is the
    // shuffle the engagement excites (8.6 Hz, above the loop); integrated, it winds up and drives
    // the slip to lock-up a shuffle period later (docs/model.md 5.2). Near lock (slip under a
    // quarter of the band) it integrates whatever the error, to break away; after the landing
    // (3 tau_r) always, so that a steady estimate error (a kiss point 0.3 bar off) is removed.
    bool landing = sig->time_s - c->t_engage_s < 3.0 * c->approach_s;
    if (landing && fabs(err) > 0.5 * c->band_radps && s > 0.25 * c->band_radps) {
        *rate = 0.0;
    }
}

/// Off-going: holding, the fill step, then the capacity target (1 + m) max(T_in - T_on, 0) +
/// M_tie with the flare PI until the handover, then a ramp out from the pressure of M_tie.
static void offgoing_law(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                         const dct_control_estimates *est, double *cmd, double *rate)
{
    double t = sig->time_s;
    *rate = 0.0;
    if (!(t >= c->t_command_s)) {
        *cmd = c->holding_pressure_bar;
        return;
    }
    if (t < c->t_fill_end_s) {
        *cmd = c->off_step_bar;
        return;
    }
    if (!isnan(c->t_handover_s)) {
        double p = c->tie_pressure_bar - c->release_rate_bar_per_s * (t - c->t_handover_s);
        *cmd = p > 0.0 ? p : 0.0;
        return;
    }
    double carried = est->input_torque_nm[DCT_CONTROL_OFF] - est->clutch_torque_nm[DCT_CONTROL_ON];
    double capacity = m->shift.off_going_step_margin * fmax(carried, 0.0) + c->tie_margin_nm;
    double force_ff = capacity / c->gain_b_nm_per_n[DCT_CONTROL_OFF];
    double flare = fmax(0.0, est->slip_radps[DCT_CONTROL_OFF]); // drum faster than the odd hub
    *cmd = pi_on_force(m, c, DCT_CONTROL_OFF, force_ff, flare, sig->state[DCT_CONTROL_INTEGRAL_OFF],
                       c->holding_pressure_bar, rate);
}

void dct_control_coordinated(const dct_model *m, const dct_controller *c, const dct_control_signals *sig,
                             dct_control_estimates *est, double *cmd, double *eff, double rates[DCT_CONTROL_STATES])
{
    for (int k = 0; k < m->clutch_count; ++k) {
        cmd[k] = eff[k] = 0.0;
    }
    int off = m->off_going_clutch, on = m->on_coming_clutch;
    dct_control_estimate(m, c, sig, est);
    oncoming_law(m, c, sig, est, &cmd[on], &eff[on], &rates[DCT_CONTROL_INTEGRAL_ON]);
    if (isnan(sig->pressure_bar[DCT_CONTROL_ON])) { // ideal actuator: applied = commanded
        est->clutch_torque_nm[DCT_CONTROL_ON] = dct_control_torque_estimate(m, c, DCT_CONTROL_ON, eff[on]);
        est->slip_decel_radps2 =
            (est->clutch_torque_nm[DCT_CONTROL_ON] - est->input_torque_nm[DCT_CONTROL_ON]) / c->j_in_kgm2;
    }
    offgoing_law(m, c, sig, est, &cmd[off], &rates[DCT_CONTROL_INTEGRAL_OFF]);
    eff[off] = cmd[off];
    if (isnan(sig->pressure_bar[DCT_CONTROL_OFF])) {
        est->clutch_torque_nm[DCT_CONTROL_OFF] = dct_control_torque_estimate(m, c, DCT_CONTROL_OFF, eff[off]);
    }
    bool handover = sig->time_s >= c->t_fill_end_s && isnan(c->t_handover_s);
    if (!handover) {
        rates[DCT_CONTROL_INTEGRAL_OFF] = 0.0; // the flare PI acts in the torque phase only
    }
    rates[DCT_CONTROL_FILTER_WHEEL] = est->wheel_accel_radps2;
    rates[DCT_CONTROL_FILTER_OFF_HUB] = est->off_hub_accel_radps2;
}

void dct_control_command_coordinated(const dct_model *m, dct_controller *c, double input_torque_nm)
{
    if (!c->coordinated) {
        return;
    }
    const dct_model_clutch *off = &m->clutches[m->off_going_clutch];
    double per_bar = c->gain_b_nm_per_n[DCT_CONTROL_OFF] * force_per_bar(m, DCT_CONTROL_OFF);
    // The fill step from the estimate, not from the plant's constraint torque.
    double p = off->kiss_point_bar + m->shift.off_going_step_margin * fabs(input_torque_nm) / per_bar;
    c->off_step_bar = p < c->holding_pressure_bar ? p : c->holding_pressure_bar;
    c->tie_margin_nm = m->shift.tie_up_margin * fabs(input_torque_nm);
    c->tie_pressure_bar = off->kiss_point_bar + c->tie_margin_nm / per_bar;
    c->t_inertia_s = c->t_off_zero_s = NAN; // known once the handover root fires
}

void dct_control_roots(const dct_controller *c, const dct_control_estimates *est, double g[DCT_CONTROL_ROOTS])
{
    for (int k = 0; k < DCT_CONTROL_ROOTS; ++k) {
        g[k] = 1.0;
    }
    if (!c->coordinated) {
        return;
    }
    if (c->phase == DCT_PHASE_TORQUE && isnan(c->t_handover_s)) {
        g[DCT_CONTROL_ROOT_HANDOVER] = est->input_torque_nm[DCT_CONTROL_OFF] - est->clutch_torque_nm[DCT_CONTROL_ON];
    }
    if (c->phase == DCT_PHASE_INERTIA) {
        double s = est->slip_radps[DCT_CONTROL_ON];
        g[DCT_CONTROL_ROOT_ENGAGE] = (s - c->target_radps) - c->approach_s * est->slip_decel_radps2;
        g[DCT_CONTROL_ROOT_BAND] = s - c->band_radps;
    }
}

void dct_control_root_directions(int dir[DCT_CONTROL_ROOTS])
{
    for (int k = 0; k < DCT_CONTROL_ROOTS; ++k) {
        dir[k] = -1;
    }
}

void dct_control_handover(dct_controller *c, const dct_model *m, double t)
{
    double kiss = m->clutches[m->off_going_clutch].kiss_point_bar;
    c->t_handover_s = t;
    // The inertia phase starts when the off-going reaches its kiss point (a breakpoint).
    c->t_inertia_s = t + (c->tie_pressure_bar - kiss) / c->release_rate_bar_per_s;
    c->t_off_zero_s = t + c->tie_pressure_bar / c->release_rate_bar_per_s;
}

void dct_control_engage(dct_controller *c, double t, double slip_radps)
{
    c->phase = DCT_PHASE_MICROSLIP;
    c->t_engage_s = t;
    c->engage_slip_radps = slip_radps;
}
