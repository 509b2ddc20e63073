// SPDX-License-Identifier: MIT
/// Equations of motion of the assembled driveline (docs/model.md).
///
/// Generalised coordinates: one angle per body, plus bearing x/y per geared body at
/// full fidelity. Elements contribute generalised forces derived from their
/// potential V and Rayleigh dissipation R (Lagrange), so the energy ledger closes:
/// this is what lets tests/test_energy.c check the balance to far better than 0.5 %.
/// Locked clutches are holonomic constraints w_a = w_b; their torques (T_lock, eq. 13)
/// are the Lagrange multipliers, found from a small dense solve each evaluation.
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "dctcal/signal.h"
#include "model/plant.h"

int dct_solve_dense(int n, double *a, double *b)
{
    // A pivot this far below the largest entry means dependent rows (a locked loop):
    // report it instead of returning huge, meaningless torques.
    double scale = 0.0;
    for (int i = 0; i < n * n; ++i) {
        scale = fmax(scale, fabs(a[i]));
    }
    for (int k = 0; k < n; ++k) {
        int piv = k;
        for (int i = k + 1; i < n; ++i) {
            if (fabs(a[i * n + k]) > fabs(a[piv * n + k])) {
                piv = i;
            }
        }
        if (!(fabs(a[piv * n + k]) > 1e-12 * scale)) {
            return -1;
        }
        if (piv != k) {
            for (int j = 0; j < n; ++j) {
                double tmp = a[k * n + j];
                a[k * n + j] = a[piv * n + j];
                a[piv * n + j] = tmp;
            }
            double tmp = b[k];
            b[k] = b[piv];
            b[piv] = tmp;
        }
        for (int i = k + 1; i < n; ++i) {
            double f = a[i * n + k] / a[k * n + k];
            for (int j = k; j < n; ++j) {
                a[i * n + j] -= f * a[k * n + j];
            }
            b[i] -= f * b[k];
        }
    }
    for (int k = n - 1; k >= 0; --k) {
        double sum = b[k];
        for (int j = k + 1; j < n; ++j) {
            sum -= a[k * n + j] * b[j];
        }
        b[k] = sum / a[k * n + k];
    }
    return 0;
}

/// Smoothed dead zone D(d): ~0 for |d| < half, d -+ half outside, C-infinity (corner radius
/// eps = 5 % of half): D(d) = d + (r(d - half) - r(d + half))/2, r(a) = sqrt(a^2 + eps^2).
/// *slope = D'(d); *integral = W(d) = int_0^d D, in closed form (docs/model.md), so that a
/// spring k D(d) has the potential k W(d) and the energy ledger stays exact with lash.
static double backlash_dead_zone(double d, double half, double *slope, double *integral)
{
    double eps = 0.05 * half;
    double ap = d - half, am = d + half;
    double rp = sqrt(ap * ap + eps * eps), rm = sqrt(am * am + eps * eps);
    *slope = 0.5 * (1.0 + ap / rp) + 0.5 * (1.0 - am / rm);
    if (integral) {
        // G(a) = int r = (a r(a) + eps^2 asinh(a/eps))/2 (asinh, odd and well conditioned,
        // instead of the log form); W(d) = d^2/2 + (G(d - half) - G(d + half) + 2 G(half))/2.
        double rh = sqrt(half * half + eps * eps);
        double g_p = 0.5 * (ap * rp + eps * eps * asinh(ap / eps));
        double g_m = 0.5 * (am * rm + eps * eps * asinh(am / eps));
        double g_h = 0.5 * (half * rh + eps * eps * asinh(half / eps));
        *integral = 0.5 * d * d + 0.5 * (g_p - g_m + 2.0 * g_h);
    }
    return 0.5 * (ap + rp) + 0.5 * (am - rm);
}

/// Bearing displacement of body i along a mesh's line of action, and its rate.
static void bearing_projection(const dct_plant *d, const double *y, int body, const dct_model_mesh *me, double *u,
                               double *du)
{
    int k = d->bearing_index[body];
    if (k < 0) {
        *u = 0.0;
        *du = 0.0;
        return;
    }
    *u = y[k] * me->sin_phi + y[k + 1] * me->cos_phi;
    *du = y[k + 2] * me->sin_phi + y[k + 3] * me->cos_phi;
}

/// Friction change of a clutch from its lining temperature (thermal effect), >= -mu floor.
static double thermal_dmu(const dct_plant *d, const double *y, int c)
{
    int k = d->thermal_index[c];
    return k >= 0 ? d->effects.thermal_dmu_per_k * y[k] : 0.0;
}

/// Shafts (section 2.1): torsional spring-dampers, with the two-stage damper effect on the
/// engine's shaft.
static void shaft_loads(const dct_model *m, const dct_plant *d, const double *y, dct_plant_out *out, double *p_damp)
{
    for (int k = 0; k < m->shaft_count; ++k) {
        const dct_model_shaft *sh = &m->shafts[k];
        double dth = y[2 * sh->a] - y[2 * sh->b];
        double dw = y[2 * sh->a + 1] - y[2 * sh->b + 1];
        double damping = sh->damping_nms_per_rad * d->damping_scale;
        double tau = sh->stiffness_nm_per_rad * dth + damping * dw;
        if (d->effects.damper_knee_rad > 0.0 && sh->a == m->engine_body) {
            // Two-stage damper: beyond the knee the spring stiffens by the ratio.
            double slope;
            tau += sh->stiffness_nm_per_rad * (d->effects.damper_stiffness_ratio - 1.0) *
                   backlash_dead_zone(dth, d->effects.damper_knee_rad, &slope, NULL);
        }
        out->torque[sh->a] -= tau;
        out->torque[sh->b] += tau;
        *p_damp += damping * dw * dw;
    }
}

/// Gear meshes (section 2.2, eq. 21-28): force along the line of action on both gears and,
/// at full fidelity, on their bearings.
static void mesh_loads(const dct_model *m, const dct_plant *d, const double *y, dct_plant_out *out, double *p_damp)
{
    for (int k = 0; k < m->mesh_count; ++k) {
        const dct_model_mesh *me = &m->meshes[k];
        double th_a = y[2 * me->a], w_a = y[2 * me->a + 1];
        double th_b = y[2 * me->b], w_b = y[2 * me->b + 1];
        double stiff, dstiff = 0.0, te = 0.0, dte = 0.0, u_a = 0.0, du_a = 0.0, u_b = 0.0, du_b = 0.0;
        if (d->full) {
            double phase = me->teeth_a * th_a;
            dct_mesh_eval(&me->stiffness, &me->te, phase, &stiff, &dstiff, &te, &dte);
            bearing_projection(d, y, me->a, me, &u_a, &du_a);
            bearing_projection(d, y, me->b, me, &u_b, &du_b);
        } else {
            stiff = me->stiffness.mean_n_per_m;
        }
        // Deflection along the line of action, d = r_a th_a + u_a - r_b th_b - u_b - e(z_a th_a)  (eq. 25).
        double lever_a = me->radius_a_m - dte * me->teeth_a; // dd/dth_a
        double defl = me->radius_a_m * th_a + u_a - me->radius_b_m * th_b - u_b - te;
        double dd = lever_a * w_a + du_a - me->radius_b_m * w_b - du_b;
        double damping = me->damping_ns_per_m * d->damping_scale;
        double half = d->lash_scale * me->backlash_half_m;
        double force, parametric;
        if (half > 0.0) {
            // Backlash: V = k(phase) W(d) and R = c (D'(d) d')^2 / 2 with D the smoothed dead
            // zone (teeth out of contact inside it): force k D + c D'^2 d', dissipation
            // c D'^2 d'^2 >= 0, and the ledger closes with the potential k W (docs/model.md).
            // W only enters through k'(phase): at constant stiffness (fast fidelity) its three
            // asinh are skipped (W >= 0, so the term was +0 there too).
            double slope, w_pot = 0.0;
            double dz = backlash_dead_zone(defl, half, &slope, dstiff != 0.0 ? &w_pot : NULL);
            damping *= slope * slope;
            force = stiff * dz + damping * dd;
            parametric = dstiff != 0.0 ? dstiff * me->teeth_a * w_pot : 0.0;
        } else {
            force = stiff * defl + damping * dd; // eq. (21)
            parametric = 0.5 * dstiff * me->teeth_a * defl * defl;
        }
        out->mesh_force_n[k] = force;
        // Q = -dV/dq - dR/dqdot with V = k(phase) d^2 / 2 (W(d) with lash); the k'(phase) term
        // keeps the time-varying stiffness energy-consistent (docs/model.md).
        out->torque[me->a] -= force * lever_a + parametric;
        out->torque[me->b] += force * me->radius_b_m;
        if (d->full) {
            out->bearing_force_x[me->a] -= force * me->sin_phi;
            out->bearing_force_y[me->a] -= force * me->cos_phi;
            out->bearing_force_x[me->b] += force * me->sin_phi;
            out->bearing_force_y[me->b] += force * me->cos_phi;
        }
        *p_damp += damping * dd * dd;
    }
}

/// Engine torque on the crank (the lagged state, or the recorded torque), with the firing
/// pulsation effect.
static void engine_load(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, const double *y,
                        dct_plant_out *out, double *p_source)
{
    if (m->engine_body < 0) {
        return;
    }
    double te = y[d->engine_torque_index];
    if (in->engine_torque_replayed) {
        // The reported torque is the engine's output: used as it is (no second lag).
        te = in->engine_torque_replayed_nm;
    }
    // The engine controller reports its mean torque: the firing pulses are not in it.
    out->engine_torque_nm = te;
    if (d->effects.firing_amplitude_nm > 0.0) {
        // Firing order of a 4-cylinder engine: two torque pulses per crank revolution.
        te += d->effects.firing_amplitude_nm * sin(2.0 * y[2 * m->engine_body]);
    }
    out->torque[m->engine_body] += te;
    *p_source += te * y[2 * m->engine_body + 1];
}

/// Torque sources against ground (benchmarks), on the bodies resolved at compile time.
static void source_loads(const dct_model *m, double t, const double *y, dct_plant_out *out, double *p_source)
{
    for (int k = 0; k < m->source_count; ++k) {
        int body = m->sources[k].body;
        double tau = dct_signal_eval(&m->sources[k].signal, t);
        out->torque[body] += tau;
        *p_source += tau * y[2 * body + 1];
    }
}

/// Road load (eq. 38) on the wheel body; returns its power.
static double road_load(const dct_model *m, const double *y, dct_plant_out *out)
{
    if (m->vehicle_body < 0) {
        return 0.0;
    }
    double w = y[2 * m->vehicle_body + 1];
    double tr = dct_model_road_torque(&m->vehicle, w);
    out->torque[m->vehicle_body] -= tr;
    return tr * w;
}

/// Clutch pressures of this instant: the controller's (through the lagged actuators when
/// they are on), or none without a controller.
static void clutch_pressures(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, const double *y,
                             dct_plant_out *out)
{
    for (int c = 0; c < m->clutch_count; ++c) {
        if (in->controlled) {
            out->pressure_cmd_bar[c] = in->pressure_cmd_bar[c];
            out->pressure_bar[c] = in->pressure_bar[c];
            if (in->lagged) {
                // The actuator sees the (delayed) profile; the applied pressure is its output.
                int k = d->actuator_index[c];
                out->pressure_bar[c] = k >= 0 ? y[k] : in->actuator_target_bar[c];
            }
            // The piston path (a run option): the piston lags the valve's pressure.
            out->piston_input_bar[c] = out->pressure_bar[c];
            if (d->piston_fill_s > 0.0 && d->piston_index[c] >= 0) out->pressure_bar[c] = y[d->piston_index[c]];
        } else if (m->clutches[c].actuation == DCT_ACTUATION_PRESSURE) {
            out->pressure_cmd_bar[c] = 0.0;
            out->pressure_bar[c] = 0.0;
        }
    }
}

/// Clutch clamp force from its actuation; also the engagement root value and T_hold.
static void clutch_forces(const dct_model *m, const dct_plant *d, double t, const double *y, int c, dct_plant_out *out)
{
    const dct_model_clutch *cl = &m->clutches[c];
    double engage, force;
    if (cl->actuation == DCT_ACTUATION_PRESSURE) {
        double p = out->pressure_bar[c];
        double offset =
            d->effects.kiss_offset_bar + (c == m->on_coming_clutch ? d->effects.oncoming_kiss_offset_bar : 0.0);
        engage = p - (cl->kiss_point_bar + offset);
        force = engage > 0.0 ? engage * 1e5 * cl->piston_area_m2 : 0.0;
    } else {
        double sig = dct_signal_eval(&cl->force_signal, t);
        out->pressure_cmd_bar[c] = sig;
        out->pressure_bar[c] = sig;
        engage = sig;
        force = sig > 0.0 ? sig * cl->max_normal_force_n : 0.0;
    }
    out->clutch_engage[c] = engage;
    out->clutch_force_n[c] = force;
    double mu0 = fmax(d->friction[c].mu_min, dct_friction_mu(&d->friction[c], 0.0, NULL) + thermal_dmu(d, y, c));
    out->clutch_hold_nm[c] = d->friction[c].peak * mu0 * force * cl->arm_m;
}

/// Sliding friction coefficient of clutch c at slip w_rel, with the thermal change, floored at
/// mu_min; *at_floor says whether the floor decided it (mu_floor_time_s, docs/metrics.md).
static double sliding_mu(const dct_model_clutch *cl, const dct_friction_params *fp, double w_rel, double dmu_thermal,
                         bool *at_floor)
{
    double mu = dct_friction_mu(fp, fabs(w_rel) * cl->sliding_radius_m, NULL);
    *at_floor = mu <= fp->mu_min || mu + dmu_thermal < fp->mu_min;
    return fmax(fp->mu_min, mu + dmu_thermal);
}

/// Clutches (section 2.4, eq. 9-14): the sliding torque by mode (or the regularised law),
/// open-clutch drag; the locked ones are listed for the constraint solve.
static void clutch_loads(const dct_model *m, const dct_plant *d, double t, const double *y, dct_plant_out *out,
                         int *locked, int *n_locked)
{
    for (int c = 0; c < m->clutch_count; ++c) {
        const dct_model_clutch *cl = &m->clutches[c];
        clutch_forces(m, d, t, y, c, out);
        out->mu_at_floor[c] = false;
        double w_rel = y[2 * cl->b + 1] - y[2 * cl->a + 1];
        double tau = 0.0;
        double dmu_thermal = thermal_dmu(d, y, c);
        out->power_friction_w[c] = 0.0;
        bool at_floor = false;
        if (d->friction_mode == DCT_FRICTION_REGULARISED) {
            double mu = sliding_mu(cl, &d->friction[c], w_rel, dmu_thermal, &at_floor);
            tau = tanh(w_rel / d->regularisation_radps) * mu * out->clutch_force_n[c] * cl->arm_m;
        } else if (d->mode[c] == DCT_CLUTCH_SLIP_FWD || d->mode[c] == DCT_CLUTCH_SLIP_BWD) {
            // The direction comes from the mode, not sign(w_rel): the right-hand side stays
            // smooth until the stick event fires at w_rel = 0.
            double mu = sliding_mu(cl, &d->friction[c], w_rel, dmu_thermal, &at_floor);
            tau = (double)d->mode[c] * mu * out->clutch_force_n[c] * cl->arm_m;
        } else if (d->mode[c] == DCT_CLUTCH_LOCKED) {
            locked[(*n_locked)++] = c;
            continue;
        } else if (d->effects.drag_torque_nm > 0.0) {
            // Open-clutch drag: viscous oil shear, saturating above 1 rad/s of slip.
            tau = d->effects.drag_torque_nm * tanh(w_rel / 1.0);
        }
        out->mu_at_floor[c] = at_floor && out->clutch_force_n[c] > 0.0;
        out->clutch_torque[c] = tau;
        out->torque[cl->a] += tau;
        out->torque[cl->b] -= tau;
        out->power_friction_w[c] = tau * w_rel;
    }
}

/// Locked clutches: their torques are the Lagrange multipliers of w_a = w_b, found from a
/// small dense solve. Adds their power to *p_constraint; -1 when the constraints are singular.
static int lock_constraints(const dct_model *m, const double *y, const int *locked, int n_locked, dct_plant_out *out,
                            double *p_constraint)
{
    if (n_locked == 0) {
        return 0;
    }
    // Constraint: a_b - a_a = -w_rel / tau_s (a stabilised w_rel = 0). With
    // a = (torque + B lambda)/J: sum_l A_kl lambda_l = rhs_k.
    double a_mat[DCT_MAX_CLUTCHES * DCT_MAX_CLUTCHES], rhs[DCT_MAX_CLUTCHES];
    double tau_s = m->solver.lock_stabilisation_s;
    for (int k = 0; k < n_locked; ++k) {
        const dct_model_clutch *ck = &m->clutches[locked[k]];
        double w_rel = y[2 * ck->b + 1] - y[2 * ck->a + 1];
        rhs[k] = -w_rel / tau_s - (out->accel[ck->b] - out->accel[ck->a]);
        for (int l = 0; l < n_locked; ++l) {
            const dct_model_clutch *cl = &m->clutches[locked[l]];
            // Column l: +1 on body a_l, -1 on body b_l; row k reads (b_k) - (a_k).
            double coef = 0.0;
            if (cl->a == ck->b) coef += 1.0 / m->bodies[ck->b].inertia_kgm2;
            if (cl->b == ck->b) coef -= 1.0 / m->bodies[ck->b].inertia_kgm2;
            if (cl->a == ck->a) coef -= 1.0 / m->bodies[ck->a].inertia_kgm2;
            if (cl->b == ck->a) coef += 1.0 / m->bodies[ck->a].inertia_kgm2;
            a_mat[k * n_locked + l] = coef;
        }
    }
    if (dct_solve_dense(n_locked, a_mat, rhs) != 0) {
        return -1;
    }
    for (int k = 0; k < n_locked; ++k) {
        int c = locked[k];
        const dct_model_clutch *cl = &m->clutches[c];
        double lambda = rhs[k];
        out->clutch_torque[c] = lambda;
        out->accel[cl->a] += lambda / m->bodies[cl->a].inertia_kgm2;
        out->accel[cl->b] -= lambda / m->bodies[cl->b].inertia_kgm2;
        double w_rel = y[2 * cl->b + 1] - y[2 * cl->a + 1];
        *p_constraint += lambda * w_rel;
    }
    return 0;
}

/// Bearings (eq. 15-20, 29-37): m x'' + c x' + k x = mesh force components.
static void bearing_dynamics(const dct_model *m, const dct_plant *d, const double *y, double *ydot,
                             const dct_plant_out *out, double *p_damp)
{
    for (int i = 0; i < m->body_count && d->full; ++i) {
        int k = d->bearing_index[i];
        if (k < 0) {
            continue;
        }
        const dct_model_body *b = &m->bodies[i];
        double vx = y[k + 2], vy = y[k + 3];
        double damping = b->bearing_damping_ns_per_m * d->damping_scale;
        *p_damp += damping * (vx * vx + vy * vy);
        if (ydot) {
            ydot[k] = vx;
            ydot[k + 1] = vy;
            ydot[k + 2] = (out->bearing_force_x[i] - b->bearing_stiffness_n_per_m * y[k] - damping * vx) / b->mass_kg;
            ydot[k + 3] =
                (out->bearing_force_y[i] - b->bearing_stiffness_n_per_m * y[k + 1] - damping * vy) / b->mass_kg;
        }
    }
}

/// The intervention PID (section 2.7) on the engine speed error against the controller's
/// reference: its output u, clamped to [-max reduction, 0], and the integral's rate *di
/// with back-calculation anti-windup.
static double intervention_pid(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, const double *y,
                               const dct_plant_out *out, double *di)
{
    const dct_intervention_def *pid = &m->engine.intervention;
    double w_e = y[2 * m->engine_body + 1];
    double err = in->speed_ref_radps - w_e;
    double integ = y[d->pid_index];
    double u_raw = pid->kp_nm_per_radps * err + pid->ki_nm_per_rad * integ +
                   pid->kd_nms2_per_rad * (in->speed_ref_rate_radps2 - out->accel[m->engine_body]);
    double u = u_raw;
    if (u > 0.0) u = 0.0;
    if (u < -pid->max_reduction_nm) u = -pid->max_reduction_nm;
    // Back-calculation anti-windup over 50 ms.
    *di = err;
    if (pid->ki_nm_per_rad > 0.0) {
        *di += (u - u_raw) / (pid->ki_nm_per_rad * 0.05);
    }
    return u;
}

/// Engine (section 3, eq. 1): map torque plus intervention (PID or open-loop reduction), through a first-order lag.
static void engine_dynamics(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, const double *y,
                            double *ydot, dct_plant_out *out)
{
    if (m->engine_body < 0) {
        return;
    }
    const dct_engine_def *e = &m->engine;
    double w_e = y[2 * m->engine_body + 1];
    out->engine_map_nm = dct_engine_map_torque(e, in->throttle, w_e * 30.0 / DCT_PI);
    if (in->engine_torque_replayed) {
        out->engine_map_nm = out->engine_torque_nm; // the lag state just follows the recording
    }
    double u = 0.0, di = 0.0;
    if (d->pid_index >= 0 && in->intervene) {
        u = intervention_pid(m, d, in, y, out, &di);
    } else if (in->torque_reduction > 0.0) {
        u = -in->torque_reduction * out->engine_map_nm; // open loop: a share of the request
    }
    double u_applied = u;
    if (d->intervention_lag_index >= 0) {
        u_applied = y[d->intervention_lag_index];
    }
    out->engine_intervention_nm = u_applied;
    if (ydot) {
        ydot[d->engine_torque_index] =
            (out->engine_map_nm + u_applied - y[d->engine_torque_index]) / e->torque_time_constant_s;
        if (d->pid_index >= 0) {
            ydot[d->pid_index] = di;
        }
        if (d->intervention_lag_index >= 0) {
            ydot[d->intervention_lag_index] = (u - u_applied) / d->effects.intervention_delay_s;
        }
    }
}

/// Angles and speeds of the bodies, then the effect states: the lagged pressure actuators
/// (first or second order) and the lumped thermal model of each pack.
static void body_and_effect_rates(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, const double *y,
                                  double *ydot, const dct_plant_out *out)
{
    for (int i = 0; i < m->body_count; ++i) {
        ydot[2 * i] = y[2 * i + 1];
        ydot[2 * i + 1] = out->accel[i];
    }
    const dct_effects *fx = &d->effects;
    for (int c = 0; c < m->clutch_count; ++c) {
        int k = d->actuator_index[c];
        if (k >= 0) {
            double target = in->controlled ? in->actuator_target_bar[c] : 0.0;
            if (d->actuator_omega_radps > 0.0) {
                double w = d->actuator_omega_radps;
                ydot[k] = y[k + 1];
                ydot[k + 1] = w * w * (target - y[k]) - 2.0 * d->actuator_zeta * w * y[k + 1];
            } else {
                ydot[k] = (target - y[k]) / fx->hydraulic_lag_s;
            }
        }
        int q = d->piston_index[c];
        if (q >= 0 && d->piston_fill_s > 0.0) { // a plant built by hand (memset) has no piston path
            // Fill and drain through different orifices: the time constant follows the direction.
            double target = in->controlled ? out->piston_input_bar[c] : y[q];
            double tau = target > y[q] ? d->piston_fill_s : d->piston_release_s;
            ydot[q] = (target - y[q]) / tau;
        }
        int h = d->thermal_index[c];
        if (h >= 0) {
            // Lumped pack: C dT/dt = friction power - G T (T above the oil temperature).
            ydot[h] = (fabs(out->power_friction_w[c]) - fx->thermal_conductance_w_per_k * y[h]) /
                      fx->thermal_capacity_j_per_k;
        }
    }
}

int dct_plant_eval(const dct_model *m, const dct_plant *d, const dct_plant_inputs *in, double t, const double *y,
                   double *ydot, dct_plant_out *out)
{
    for (int i = 0; i < m->body_count; ++i) {
        out->torque[i] = 0.0;
        out->bearing_force_x[i] = 0.0;
        out->bearing_force_y[i] = 0.0;
    }
    // The order of the elements is the order of the power sums: kept, so traces stay bit-identical.
    double p_damp = 0.0, p_source = 0.0;
    shaft_loads(m, d, y, out, &p_damp);
    mesh_loads(m, d, y, out, &p_damp);
    engine_load(m, d, in, y, out, &p_source);
    source_loads(m, t, y, out, &p_source);
    double p_road = road_load(m, y, out);

    int locked[DCT_MAX_CLUTCHES], n_locked = 0;
    clutch_pressures(m, d, in, y, out);
    clutch_loads(m, d, t, y, out, locked, &n_locked);
    for (int i = 0; i < m->body_count; ++i) {
        out->accel[i] = out->torque[i] / m->bodies[i].inertia_kgm2;
    }
    double p_constraint = 0.0;
    if (lock_constraints(m, y, locked, n_locked, out, &p_constraint) != 0) {
        return -1;
    }
    bearing_dynamics(m, d, y, ydot, out, &p_damp);
    engine_dynamics(m, d, in, y, ydot, out);
    if (ydot) {
        body_and_effect_rates(m, d, in, y, ydot, out);
    }
    out->power_source_w = p_source;
    out->power_damping_w = p_damp;
    out->power_road_w = p_road;
    out->power_constraint_w = p_constraint;
    if (ydot) {
        // A double is an infinity or a NaN when its 11 exponent bits are all set; adding 1 to
        // that field then carries into the sign bit. One branch-free integer pass that the
        // compiler vectorises, instead of a test per state.
        const uint64_t exponent = 0x7ff0000000000000u, exponent_one = 0x0010000000000000u;
        uint64_t carry = 0;
        for (int i = 0; i < d->n_state; ++i) {
            uint64_t bits;
            memcpy(&bits, &ydot[i], sizeof bits);
            carry |= (bits & exponent) + exponent_one;
        }
        if (carry >> 63) {
            return 1;
        }
    }
    return 0;
}

void dct_plant_energy(const dct_model *m, const dct_plant *d, const double *y, double *kinetic_j, double *potential_j)
{
    double ke = 0.0, pe = 0.0;
    for (int i = 0; i < m->body_count; ++i) {
        double w = y[2 * i + 1];
        ke += 0.5 * m->bodies[i].inertia_kgm2 * w * w;
        int k = d->bearing_index[i];
        if (d->full && k >= 0) {
            ke += 0.5 * m->bodies[i].mass_kg * (y[k + 2] * y[k + 2] + y[k + 3] * y[k + 3]);
            pe += 0.5 * m->bodies[i].bearing_stiffness_n_per_m * (y[k] * y[k] + y[k + 1] * y[k + 1]);
        }
    }
    for (int k = 0; k < m->shaft_count; ++k) {
        const dct_model_shaft *sh = &m->shafts[k];
        double dth = y[2 * sh->a] - y[2 * sh->b];
        pe += 0.5 * sh->stiffness_nm_per_rad * dth * dth;
        if (d->effects.damper_knee_rad > 0.0 && sh->a == m->engine_body) {
            double slope, w_pot; // the second stage's spring: potential k (ratio - 1) W
            (void)backlash_dead_zone(dth, d->effects.damper_knee_rad, &slope, &w_pot);
            pe += sh->stiffness_nm_per_rad * (d->effects.damper_stiffness_ratio - 1.0) * w_pot;
        }
    }
    for (int k = 0; k < m->mesh_count; ++k) {
        const dct_model_mesh *me = &m->meshes[k];
        double th_a = y[2 * me->a], th_b = y[2 * me->b];
        double stiff, te = 0.0, u_a = 0.0, du_a, u_b = 0.0, du_b;
        if (d->full) {
            double phase = me->teeth_a * th_a;
            double dk, de;
            dct_mesh_eval(&me->stiffness, &me->te, phase, &stiff, &dk, &te, &de);
            bearing_projection(d, y, me->a, me, &u_a, &du_a);
            bearing_projection(d, y, me->b, me, &u_b, &du_b);
        } else {
            stiff = me->stiffness.mean_n_per_m;
        }
        double defl = me->radius_a_m * th_a + u_a - me->radius_b_m * th_b - u_b - te;
        double half = d->lash_scale * me->backlash_half_m;
        if (half > 0.0) {
            double slope, w_pot;
            (void)backlash_dead_zone(defl, half, &slope, &w_pot);
            pe += stiff * w_pot;
        } else {
            pe += 0.5 * stiff * defl * defl;
        }
    }
    *kinetic_j = ke;
    *potential_j = pe;
}
