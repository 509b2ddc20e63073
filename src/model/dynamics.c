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
#include <string.h>

#include "dctcal/signal.h"
#include "sim/sim_impl.h"

/// Gaussian elimination with partial pivoting on an n x n system (n small). -1 if singular.
static int solve_dense(int n, double *a, double *b)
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

int dct_solve_dense(int n, double *a, double *b)
{
    return solve_dense(n, a, b);
}

/// Smoothed dead zone: ~0 for |d| < half, d -+ half outside, C-infinity (corner radius 5 % of half).
static double backlash_dead_zone(double d, double half, double *slope)
{
    double eps = 0.05 * half;
    double ap = d - half, am = d + half;
    double rp = sqrt(ap * ap + eps * eps), rm = sqrt(am * am + eps * eps);
    *slope = 0.5 * (1.0 + ap / rp) + 0.5 * (1.0 - am / rm);
    return 0.5 * (ap + rp) + 0.5 * (am - rm);
}

/// Bearing displacement of body i along a mesh's line of action, and its rate.
static void bearing_projection(const dct_sim *s, const double *y, int body, const dct_model_mesh *me, double *u,
                               double *du)
{
    int k = s->bearing_index[body];
    if (k < 0) {
        *u = 0.0;
        *du = 0.0;
        return;
    }
    *u = y[k] * me->sin_phi + y[k + 1] * me->cos_phi;
    *du = y[k + 2] * me->sin_phi + y[k + 3] * me->cos_phi;
}

/// Friction change of a clutch from its lining temperature (thermal effect), >= -mu floor.
static double thermal_dmu(const dct_sim *s, const double *y, int c)
{
    int k = s->thermal_index[c];
    return k >= 0 ? s->opt.effects.thermal_dmu_per_k * y[k] : 0.0;
}

/// Clutch clamp force from its actuation; also the engagement root value and T_hold.
static void clutch_forces(dct_sim *s, double t, const double *y, int c)
{
    const dct_model_clutch *cl = &s->model->clutches[c];
    double engage, force;
    if (cl->actuation == DCT_ACTUATION_PRESSURE) {
        double p = s->pressure_bar[c];
        engage = p - (cl->kiss_point_bar + s->opt.effects.kiss_offset_bar);
        force = engage > 0.0 ? engage * 1e5 * cl->piston_area_m2 : 0.0;
    } else {
        double sig = dct_signal_eval(&cl->force_signal, t);
        s->pressure_cmd_bar[c] = sig;
        s->pressure_bar[c] = sig;
        engage = sig;
        force = sig > 0.0 ? sig * cl->max_normal_force_n : 0.0;
    }
    s->clutch_engage[c] = engage;
    s->clutch_force_n[c] = force;
    double mu0 = fmax(s->friction[c].mu_min, dct_friction_mu(&s->friction[c], 0.0, NULL) + thermal_dmu(s, y, c));
    s->clutch_hold_nm[c] = s->friction[c].peak * mu0 * force * cl->arm_m;
}

int dct_dyn_eval_cached(dct_sim *s, double t, const double *y, double *ydot)
{
    size_t bytes = (size_t)s->n_state * sizeof(double);
    if (s->cache_valid && t == s->cache_t && (!ydot || s->cache_has_ydot) && memcmp(y, s->cache_y, bytes) == 0) {
        if (ydot) {
            memcpy(ydot, s->cache_ydot, bytes);
        }
        return 0;
    }
    int rc = dct_dyn_eval(s, t, y, ydot);
    if (rc == 0) {
        s->cache_valid = true;
        s->cache_has_ydot = ydot != NULL;
        s->cache_t = t;
        memcpy(s->cache_y, y, bytes);
        if (ydot) {
            memcpy(s->cache_ydot, ydot, bytes);
        }
    }
    return rc;
}

int dct_dyn_eval(dct_sim *s, double t, const double *y, double *ydot)
{
    const dct_model *m = s->model;
    s->cache_valid = false;
    const dct_problem *p = s->problem;
    const int nb = m->body_count;
    for (int i = 0; i < nb; ++i) {
        s->torque[i] = 0.0;
        s->bearing_force_x[i] = 0.0;
        s->bearing_force_y[i] = 0.0;
    }
    double p_damp = 0.0;

    for (int k = 0; k < m->shaft_count; ++k) {
        const dct_model_shaft *sh = &m->shafts[k];
        double dth = y[2 * sh->a] - y[2 * sh->b];
        double dw = y[2 * sh->a + 1] - y[2 * sh->b + 1];
        double tau = sh->stiffness_nm_per_rad * dth + sh->damping_nms_per_rad * dw;
        if (s->opt.effects.damper_knee_rad > 0.0 && sh->a == m->engine_body) {
            // Two-stage damper: beyond the knee the spring stiffens by the ratio.
            double slope;
            tau += sh->stiffness_nm_per_rad * (s->opt.effects.damper_stiffness_ratio - 1.0) *
                   backlash_dead_zone(dth, s->opt.effects.damper_knee_rad, &slope);
        }
        s->torque[sh->a] -= tau;
        s->torque[sh->b] += tau;
        p_damp += sh->damping_nms_per_rad * dw * dw;
    }

    for (int k = 0; k < m->mesh_count; ++k) {
        const dct_model_mesh *me = &m->meshes[k];
        double th_a = y[2 * me->a], w_a = y[2 * me->a + 1];
        double th_b = y[2 * me->b], w_b = y[2 * me->b + 1];
        double stiff, dstiff = 0.0, te = 0.0, dte = 0.0, u_a = 0.0, du_a = 0.0, u_b = 0.0, du_b = 0.0;
        if (s->full) {
            double phase = me->teeth_a * th_a;
            dct_mesh_eval(&me->stiffness, &me->te, phase, &stiff, &dstiff, &te, &dte);
            bearing_projection(s, y, me->a, me, &u_a, &du_a);
            bearing_projection(s, y, me->b, me, &u_b, &du_b);
        } else {
            stiff = me->stiffness.mean_n_per_m;
        }
        // Deflection along the line of action, d = r_a th_a + u_a - r_b th_b - u_b - e(z_a th_a)  (eq. 25).
        double lever_a = me->radius_a_m - dte * me->teeth_a; // dd/dth_a
        double d = me->radius_a_m * th_a + u_a - me->radius_b_m * th_b - u_b - te;
        double dd = lever_a * w_a + du_a - me->radius_b_m * w_b - du_b;
        if (s->opt.effects.backlash_deg > 0.0) {
            // Backlash: a smoothed dead zone of the deflection (teeth out of contact inside it).
            double slope;
            d = backlash_dead_zone(d, 0.5 * s->opt.effects.backlash_deg * DCT_PI / 180.0 * me->radius_a_m, &slope);
            dd *= slope;
        }
        double force = stiff * d + me->damping_ns_per_m * dd; // eq. (21)
        s->mesh_force_n[k] = force;
        // Q = -dV/dq - dR/dqdot with V = k(phase) d^2 / 2; the k'(phase) term keeps the
        // time-varying stiffness energy-consistent (docs/model.md).
        s->torque[me->a] -= force * lever_a + 0.5 * dstiff * me->teeth_a * d * d;
        s->torque[me->b] += force * me->radius_b_m;
        if (s->full) {
            s->bearing_force_x[me->a] -= force * me->sin_phi;
            s->bearing_force_y[me->a] -= force * me->cos_phi;
            s->bearing_force_x[me->b] += force * me->sin_phi;
            s->bearing_force_y[me->b] += force * me->cos_phi;
        }
        p_damp += me->damping_ns_per_m * dd * dd;
    }

    double p_source = 0.0;
    if (m->engine_body >= 0) {
        double te = y[s->engine_torque_index];
        if (s->opt.replay && s->opt.replay->engine_torque_nm) {
            // The reported torque is the engine's output: used as it is (no second lag).
            te = dct_interp1(s->opt.replay->time_s, s->opt.replay->engine_torque_nm, s->opt.replay->sample_count, t);
        }
        // The engine controller reports its mean torque: the firing pulses are not in it.
        s->engine_torque_nm = te;
        if (s->opt.effects.firing_amplitude_nm > 0.0) {
            // Firing order of a 4-cylinder engine: two torque pulses per crank revolution.
            te += s->opt.effects.firing_amplitude_nm * sin(2.0 * y[2 * m->engine_body]);
        }
        s->torque[m->engine_body] += te;
        p_source += te * y[2 * m->engine_body + 1];
    }
    for (unsigned k = 0; k < p->torque_source_count; ++k) {
        int body = dct_problem_body_index(p, p->torque_sources[k].body);
        double tau = dct_signal_eval(&p->torque_sources[k].signal, t);
        s->torque[body] += tau;
        p_source += tau * y[2 * body + 1];
    }
    double p_road = 0.0;
    if (m->vehicle_body >= 0) {
        const dct_vehicle_def *v = p->vehicle;
        double w = y[2 * m->vehicle_body + 1];
        double tr = dct_model_road_torque(v, w);
        s->torque[m->vehicle_body] -= tr;
        p_road = tr * w;
    }

    // Clutches: sliding torque, or a constraint when locked.
    double actuator_target[DCT_MAX_CLUTCHES];
    if (s->ctl.active) {
        dct_control_pressures(s, t, s->pressure_cmd_bar, s->pressure_bar);
        const dct_effects *fx = &s->opt.effects;
        if (fx->hydraulic_dead_time_s > 0.0 || fx->hydraulic_lag_s > 0.0) {
            // The actuator sees the (delayed) profile; the applied pressure is its output.
            double cmd_delayed[DCT_MAX_CLUTCHES];
            dct_control_pressures(s, t - fx->hydraulic_dead_time_s, cmd_delayed, actuator_target);
            for (int c = 0; c < m->clutch_count; ++c) {
                int k = s->actuator_index[c];
                s->pressure_bar[c] = k >= 0 ? y[k] : actuator_target[c];
            }
        }
    }
    int locked[DCT_MAX_CLUTCHES], n_locked = 0;
    for (int c = 0; c < m->clutch_count; ++c) {
        const dct_model_clutch *cl = &m->clutches[c];
        if (!s->ctl.active && cl->actuation == DCT_ACTUATION_PRESSURE) {
            s->pressure_cmd_bar[c] = 0.0;
            s->pressure_bar[c] = 0.0;
        }
        clutch_forces(s, t, y, c);
        double w_rel = y[2 * cl->b + 1] - y[2 * cl->a + 1];
        double tau = 0.0;
        double dmu_thermal = thermal_dmu(s, y, c);
        s->power_friction_w[c] = 0.0;
        if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
            double mu = fmax(s->friction[c].mu_min,
                             dct_friction_mu(&s->friction[c], fabs(w_rel) * cl->sliding_radius_m, NULL) + dmu_thermal);
            tau = tanh(w_rel / s->opt.regularisation_radps) * mu * s->clutch_force_n[c] * cl->arm_m;
        } else if (s->mode[c] == DCT_CLUTCH_SLIP_FWD || s->mode[c] == DCT_CLUTCH_SLIP_BWD) {
            // The direction comes from the mode, not sign(w_rel): the right-hand side stays
            // smooth until the stick event fires at w_rel = 0.
            double mu = fmax(s->friction[c].mu_min,
                             dct_friction_mu(&s->friction[c], fabs(w_rel) * cl->sliding_radius_m, NULL) + dmu_thermal);
            tau = (double)s->mode[c] * mu * s->clutch_force_n[c] * cl->arm_m;
        } else if (s->mode[c] == DCT_CLUTCH_LOCKED) {
            locked[n_locked++] = c;
            continue;
        } else if (s->opt.effects.drag_torque_nm > 0.0) {
            // Open-clutch drag: viscous oil shear, saturating above 1 rad/s of slip.
            tau = s->opt.effects.drag_torque_nm * tanh(w_rel / 1.0);
        }
        s->clutch_torque[c] = tau;
        s->torque[cl->a] += tau;
        s->torque[cl->b] -= tau;
        s->power_friction_w[c] = tau * w_rel;
    }

    for (int i = 0; i < nb; ++i) {
        s->accel[i] = s->torque[i] / m->bodies[i].inertia_kgm2;
    }
    double p_constraint = 0.0;
    if (n_locked > 0) {
        // Constraint: a_b - a_a = -w_rel / tau_s (a stabilised w_rel = 0). With
        // a = (torque + B lambda)/J: sum_l A_kl lambda_l = rhs_k.
        double a_mat[DCT_MAX_CLUTCHES * DCT_MAX_CLUTCHES], rhs[DCT_MAX_CLUTCHES];
        double tau_s = p->solver.lock_stabilisation_s;
        for (int k = 0; k < n_locked; ++k) {
            const dct_model_clutch *ck = &m->clutches[locked[k]];
            double w_rel = y[2 * ck->b + 1] - y[2 * ck->a + 1];
            rhs[k] = -w_rel / tau_s - (s->accel[ck->b] - s->accel[ck->a]);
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
        if (solve_dense(n_locked, a_mat, rhs) != 0) {
            return -1;
        }
        for (int k = 0; k < n_locked; ++k) {
            int c = locked[k];
            const dct_model_clutch *cl = &m->clutches[c];
            double lambda = rhs[k];
            s->clutch_torque[c] = lambda;
            s->accel[cl->a] += lambda / m->bodies[cl->a].inertia_kgm2;
            s->accel[cl->b] -= lambda / m->bodies[cl->b].inertia_kgm2;
            double w_rel = y[2 * cl->b + 1] - y[2 * cl->a + 1];
            p_constraint += lambda * w_rel;
        }
    }

    // Bearings (eq. 15-20, 29-37): m x'' + c x' + k x = mesh force components.
    for (int i = 0; i < nb && s->full; ++i) {
        int k = s->bearing_index[i];
        if (k < 0) {
            continue;
        }
        const dct_model_body *b = &m->bodies[i];
        double vx = y[k + 2], vy = y[k + 3];
        p_damp += b->bearing_damping_ns_per_m * (vx * vx + vy * vy);
        if (ydot) {
            ydot[k] = vx;
            ydot[k + 1] = vy;
            ydot[k + 2] = (s->bearing_force_x[i] - b->bearing_stiffness_n_per_m * y[k] - b->bearing_damping_ns_per_m * vx) / b->mass_kg;
            ydot[k + 3] = (s->bearing_force_y[i] - b->bearing_stiffness_n_per_m * y[k + 1] - b->bearing_damping_ns_per_m * vy) / b->mass_kg;
        }
    }

    // Engine: map torque plus intervention, through a first-order lag.
    if (m->engine_body >= 0) {
        const dct_engine_def *e = p->engine;
        double w_e = y[2 * m->engine_body + 1];
        double thr = s->ctl.active ? s->ctl.throttle : 0.0;
        s->engine_map_nm = dct_engine_map_torque(e, thr, w_e * 30.0 / DCT_PI);
        if (s->opt.replay && s->opt.replay->engine_torque_nm) {
            s->engine_map_nm = s->engine_torque_nm; // the lag state just follows the recording
        }
        double u = 0.0, di = 0.0;
        if (s->pid_index >= 0 && s->ctl.intervention && s->ctl.phase == DCT_PHASE_INERTIA &&
            !(s->opt.replay && s->opt.replay->engine_torque_nm)) {
            const dct_intervention_def *pid = &e->intervention;
            int on_hub = m->clutches[m->on_coming_clutch].b;
            double w_target = y[2 * on_hub + 1];
            double frac = (t - s->ctl.t_inertia_s) / pid->sync_time_s;
            double w_ref, dw_ref;
            if (frac < 1.0) {
                w_ref = s->ctl.engine_speed_at_inertia_radps + (w_target - s->ctl.engine_speed_at_inertia_radps) * frac;
                dw_ref = (w_target - s->ctl.engine_speed_at_inertia_radps) / pid->sync_time_s;
            } else {
                w_ref = w_target;
                dw_ref = 0.0;
            }
            double err = w_ref - w_e;
            double integ = y[s->pid_index];
            double u_raw = pid->kp_nm_per_radps * err + pid->ki_nm_per_rad * integ +
                           pid->kd_nms2_per_rad * (dw_ref - s->accel[m->engine_body]);
            u = u_raw;
            if (u > 0.0) u = 0.0;
            if (u < -pid->max_reduction_nm) u = -pid->max_reduction_nm;
            // Back-calculation anti-windup over 50 ms.
            di = err;
            if (pid->ki_nm_per_rad > 0.0) {
                di += (u - u_raw) / (pid->ki_nm_per_rad * 0.05);
            }
        }
        double u_applied = u;
        if (s->intervention_lag_index >= 0) {
            u_applied = y[s->intervention_lag_index];
        }
        s->engine_intervention_nm = u_applied;
        if (ydot) {
            ydot[s->engine_torque_index] =
                (s->engine_map_nm + u_applied - y[s->engine_torque_index]) / e->torque_time_constant_s;
            if (s->pid_index >= 0) {
                ydot[s->pid_index] = di;
            }
            if (s->intervention_lag_index >= 0) {
                ydot[s->intervention_lag_index] = (u - u_applied) / s->opt.effects.intervention_delay_s;
            }
        }
    }

    if (ydot) {
        for (int i = 0; i < nb; ++i) {
            ydot[2 * i] = y[2 * i + 1];
            ydot[2 * i + 1] = s->accel[i];
        }
        const dct_effects *fx = &s->opt.effects;
        for (int c = 0; c < m->clutch_count; ++c) {
            int k = s->actuator_index[c];
            if (k >= 0) {
                double target = s->ctl.active ? actuator_target[c] : 0.0;
                if (s->actuator_omega_radps > 0.0) {
                    double w = s->actuator_omega_radps;
                    ydot[k] = y[k + 1];
                    ydot[k + 1] = w * w * (target - y[k]) - 2.0 * s->actuator_zeta * w * y[k + 1];
                } else {
                    ydot[k] = (target - y[k]) / fx->hydraulic_lag_s;
                }
            }
            int h = s->thermal_index[c];
            if (h >= 0) {
                // Lumped pack: C dT/dt = friction power - G T (T above the oil temperature).
                ydot[h] = (fabs(s->power_friction_w[c]) - fx->thermal_conductance_w_per_k * y[h]) /
                          fx->thermal_capacity_j_per_k;
            }
        }
    }
    s->power_source_w = p_source;
    s->power_damping_w = p_damp;
    s->power_road_w = p_road;
    s->power_constraint_w = p_constraint;
    if (ydot) {
        for (int i = 0; i < s->n_state; ++i) {
            if (!isfinite(ydot[i])) {
                return 1;
            }
        }
    }
    return 0;
}

void dct_dyn_energy(dct_sim *s, const double *y, double *kinetic_j, double *potential_j)
{
    const dct_model *m = s->model;
    double ke = 0.0, pe = 0.0;
    for (int i = 0; i < m->body_count; ++i) {
        double w = y[2 * i + 1];
        ke += 0.5 * m->bodies[i].inertia_kgm2 * w * w;
        int k = s->bearing_index[i];
        if (s->full && k >= 0) {
            ke += 0.5 * m->bodies[i].mass_kg * (y[k + 2] * y[k + 2] + y[k + 3] * y[k + 3]);
            pe += 0.5 * m->bodies[i].bearing_stiffness_n_per_m * (y[k] * y[k] + y[k + 1] * y[k + 1]);
        }
    }
    for (int k = 0; k < m->shaft_count; ++k) {
        const dct_model_shaft *sh = &m->shafts[k];
        double dth = y[2 * sh->a] - y[2 * sh->b];
        pe += 0.5 * sh->stiffness_nm_per_rad * dth * dth;
    }
    for (int k = 0; k < m->mesh_count; ++k) {
        const dct_model_mesh *me = &m->meshes[k];
        double th_a = y[2 * me->a], th_b = y[2 * me->b];
        double stiff, te = 0.0, u_a = 0.0, du_a, u_b = 0.0, du_b;
        if (s->full) {
            double phase = me->teeth_a * th_a;
            double dk, de;
            dct_mesh_eval(&me->stiffness, &me->te, phase, &stiff, &dk, &te, &de);
            bearing_projection(s, y, me->a, me, &u_a, &du_a);
            bearing_projection(s, y, me->b, me, &u_b, &du_b);
        } else {
            stiff = me->stiffness.mean_n_per_m;
        }
        double d = me->radius_a_m * th_a + u_a - me->radius_b_m * th_b - u_b - te;
        pe += 0.5 * stiff * d * d;
    }
    *kinetic_j = ke;
    *potential_j = pe;
}
