// SPDX-License-Identifier: MIT
/// Initial conditions (docs/model.md, "Initial state").
///
/// from_schedule: the vehicle speed is chosen so that, accelerating as a rigid
/// driveline in the old gear, the car reaches the schedule's upshift speed after
/// settle_time_s. Every body turns at its kinematic speed, and the angles and bearing
/// displacements are solved so the elastic elements carry exactly the torques of that
/// uniform acceleration (no start-up transient). Explicit: speeds from the file.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/signal.h"
#include "sim/sim_impl.h"

/// Sets initial modes from the clamp force and slip of every clutch, then resolves locks.
static int initial_modes(dct_sim *s, double *y)
{
    const dct_model *m = s->model;
    dct_sim_eval(s, 0.0, y, NULL); // pressures and forces at t = 0
    for (int c = 0; c < m->clutch_count; ++c) {
        const dct_model_clutch *cl = &m->clutches[c];
        double w_rel = y[2 * cl->b + 1] - y[2 * cl->a + 1];
        if (s->out.clutch_engage[c] <= 0.0) {
            s->plant.mode[c] = DCT_CLUTCH_FREE;
        } else if (w_rel > 0.0) {
            s->plant.mode[c] = DCT_CLUTCH_SLIP_FWD;
        } else if (w_rel < 0.0) {
            s->plant.mode[c] = DCT_CLUTCH_SLIP_BWD;
        } else {
            s->plant.mode[c] = DCT_CLUTCH_LOCKED;
        }
    }
    return dct_resolve_modes(s, 0.0, y, 0u);
}

/// Largest preload system: an angle per body, bearing x/y per body, the acceleration.
#define PRELOAD_NMAX (DCT_MAX_BODIES * 3)
/// Damped Newton steps of one preload solve.
#define PRELOAD_ITER 40

static int find_root(const int *parent, int i)
{
    while (parent[i] != i) {
        i = parent[i];
    }
    return i;
}

/// The unknowns of the preload solve: one angle per group of bodies locked together (except
/// the reference's group), bearing x/y per bearing body, and the common acceleration.
typedef struct preload_layout {
    int nb;               ///< bodies
    int ref;              ///< the reference body: its group's angle is held at ref_angle_rad
    double ref_angle_rad; ///< the reference's angle (0 for the vehicle; the pinned phase at full fidelity)
    int n;                ///< unknowns
    int n_groups;
    int bearing_unknown0;
    int alpha_unknown;
    int parent[DCT_MAX_BODIES]; ///< union-find over locked clutches
    int unknown_of_group[DCT_MAX_BODIES];
    int group_rep[DCT_MAX_BODIES];
} preload_layout;

/// Groups the bodies by locked clutches and numbers the unknowns; 0 or a status with msg.
static dct_status preload_layout_make(const dct_sim *s, const double *ratio, int ref, preload_layout *L, char *msg,
                                      size_t msg_size)
{
    const dct_model *m = s->model;
    int nb = m->body_count;
    L->nb = nb;
    for (int i = 0; i < nb; ++i) {
        L->parent[i] = i;
    }
    for (int c = 0; c < m->clutch_count; ++c) {
        if (s->plant.mode[c] == DCT_CLUTCH_LOCKED) {
            int ra = find_root(L->parent, m->clutches[c].a), rb = find_root(L->parent, m->clutches[c].b);
            if (ra != rb) {
                L->parent[rb] = ra;
            }
        }
    }
    L->ref = ref;
    int ref_root = find_root(L->parent, L->ref);
    int n = 0;
    L->n_groups = 0;
    for (int i = 0; i < nb; ++i) {
        L->unknown_of_group[i] = -1;
    }
    for (int i = 0; i < nb; ++i) {
        if (find_root(L->parent, i) == i && !isnan(ratio[i])) {
            L->group_rep[L->n_groups++] = i;
            if (i != ref_root) {
                L->unknown_of_group[i] = n++;
            }
        }
    }
    L->bearing_unknown0 = n;
    int n_bearing = 0;
    for (int i = 0; i < nb; ++i) {
        if (s->plant.full && s->plant.bearing_index[i] >= 0) {
            n_bearing += 2;
        }
    }
    n += n_bearing;
    L->alpha_unknown = n++;
    L->n = n;
    if (n != L->n_groups + n_bearing) {
        snprintf(msg, msg_size, "initial state: %d unknowns for %d equations", n, L->n_groups + n_bearing);
        return DCT_ERR_SOLVER;
    }
    if (n > PRELOAD_NMAX) {
        snprintf(msg, msg_size, "initial state: too many unknowns (%d)", n);
        return DCT_ERR_SOLVER;
    }
    return DCT_OK;
}

/// Maps the unknowns z into the state y.
static void preload_apply(const dct_sim *s, const preload_layout *L, const double *z, double *y)
{
    int ref_root = find_root(L->parent, L->ref);
    for (int i = 0; i < L->nb; ++i) {
        int r = find_root(L->parent, i);
        y[2 * i] = r == ref_root ? L->ref_angle_rad : L->unknown_of_group[r] >= 0 ? z[L->unknown_of_group[r]] : 0.0;
    }
    int b = L->bearing_unknown0;
    for (int i = 0; i < L->nb; ++i) {
        if (s->plant.full && s->plant.bearing_index[i] >= 0) {
            y[s->plant.bearing_index[i]] = z[b++];
            y[s->plant.bearing_index[i] + 1] = z[b++];
        }
    }
}

/// The residual at z: each group's acceleration minus its rigid-body share of alpha, and
/// the bearing accelerations. Non-zero when the model evaluation fails.
static int preload_residual(dct_sim *s, const preload_layout *L, const double *ratio, const double *z, double *y,
                            double *ydot, double *res)
{
    preload_apply(s, L, z, y);
    if (dct_sim_eval(s, 0.0, y, ydot) != 0) {
        return -1;
    }
    int e = 0;
    for (int g = 0; g < L->n_groups; ++g) {
        res[e++] = s->out.accel[L->group_rep[g]] - ratio[L->group_rep[g]] * z[L->alpha_unknown];
    }
    for (int i = 0; i < L->nb; ++i) {
        if (s->plant.full && s->plant.bearing_index[i] >= 0) {
            res[e++] = ydot[s->plant.bearing_index[i] + 2];
            res[e++] = ydot[s->plant.bearing_index[i] + 3];
        }
    }
    return 0;
}

/// Solves jac dz = rhs (rhs is overwritten with dz) after scaling every row, then every column,
/// to a largest entry of 1. The unknowns mix radians, metres and rad/s^2 and the rows
/// accelerations of bodies from 5e-5 to 150 kg m^2: unscaled, the entries span 1e-1..1e11 and the
/// pivot test of dct_solve_dense (relative to the largest entry) calls a regular system singular.
static int preload_solve_scaled(int n, double *jac, double *rhs)
{
    double col_scale[PRELOAD_NMAX];
    for (int k = 0; k < n; ++k) {
        double r = 0.0;
        for (int j = 0; j < n; ++j) {
            r = fmax(r, fabs(jac[k * n + j]));
        }
        if (!(r > 0.0)) {
            return -1; // an equation no unknown enters
        }
        for (int j = 0; j < n; ++j) {
            jac[k * n + j] /= r;
        }
        rhs[k] /= r;
    }
    for (int j = 0; j < n; ++j) {
        double c = 0.0;
        for (int k = 0; k < n; ++k) {
            c = fmax(c, fabs(jac[k * n + j]));
        }
        if (!(c > 0.0)) {
            return -1; // an unknown no equation sees
        }
        col_scale[j] = c;
        for (int k = 0; k < n; ++k) {
            jac[k * n + j] /= c;
        }
    }
    if (dct_solve_dense(n, jac, rhs) != 0) {
        return -1;
    }
    for (int j = 0; j < n; ++j) {
        rhs[j] /= col_scale[j];
    }
    return 0;
}

/// The body whose angle the full-fidelity preload holds: the slowest geared body (smallest
/// |kinematic ratio| among the meshes' gears), or the vehicle when no mesh turns with it.
/// Its angle fixes the mesh phases; the elements between it and the vehicle (half shafts)
/// carry no mesh, so their twist moves the vehicle's angle instead of every mesh phase.
static int preload_phase_body(const dct_model *m, const double *ratio)
{
    int best = m->vehicle_body;
    double best_ratio = INFINITY;
    for (int k = 0; k < m->mesh_count; ++k) {
        int gears[2] = {m->meshes[k].a, m->meshes[k].b};
        for (int g = 0; g < 2; ++g) {
            double r = fabs(ratio[gears[g]]);
            if (r > 0.0 && r < best_ratio) { // NaN (not turning with the vehicle) fails both
                best_ratio = r;
                best = gears[g];
            }
        }
    }
    return best;
}

/// Largest residual at z (the convergence measure of the preload), or INFINITY when the model
/// evaluation fails there.
static double preload_norm(dct_sim *s, const preload_layout *L, const double *ratio, const double *z, double *y,
                           double *ydot, double *res)
{
    if (preload_residual(s, L, ratio, z, y, ydot, res) != 0) {
        return INFINITY;
    }
    double norm = 0.0;
    for (int k = 0; k < L->n; ++k) {
        norm = fmax(norm, fabs(res[k]));
    }
    return norm;
}

/// The static preload: angles, bearing displacements and the common acceleration so that every
/// body accelerates at ratio_i * alpha (a rigid-body motion), the body `ref` holding the angle it
/// has in y. A damped Newton method with a finite-difference Jacobian (the system is linear at
/// fast fidelity): each step is halved until the largest residual falls (the dead zone of a
/// lashed mesh makes the full step overshoot), at most PRELOAD_ITER steps. The state is the
/// best iterate found.
static dct_status preload(dct_sim *s, double *y, const double *ratio, int ref, double alpha0, char *msg,
                          size_t msg_size)
{
    preload_layout L;
    dct_status st = preload_layout_make(s, ratio, ref, &L, msg, msg_size);
    if (st != DCT_OK) {
        return st;
    }
    L.ref_angle_rad = y[2 * ref];
    int n = L.n;
    static _Thread_local double jac[PRELOAD_NMAX * PRELOAD_NMAX];
    double z[PRELOAD_NMAX], trial[PRELOAD_NMAX], res0[PRELOAD_NMAX], res1[PRELOAD_NMAX];
    memset(z, 0, sizeof z);
    // Start from the angles already in y (a previous, simpler solve) and its acceleration.
    for (int g = 0; g < L.nb; ++g) {
        if (L.unknown_of_group[g] >= 0) {
            z[L.unknown_of_group[g]] = y[2 * g];
        }
    }
    z[L.alpha_unknown] = alpha0;

    double ydot[DCT_MAX_STATE] = {0}; // entries the reduced (stage-1) model does not write stay 0
    bool converged = false;
    double norm = preload_norm(s, &L, ratio, z, y, ydot, res0);
    for (int iter = 0; iter < PRELOAD_ITER && !converged; ++iter) {
        if (!isfinite(norm)) {
            snprintf(msg, msg_size, "initial state: model evaluation failed");
            return DCT_ERR_SOLVER;
        }
        // Accelerations to 1e-7 of the largest rigid-body one (the FD Jacobian limits more).
        double scale = 1e-9;
        for (int g = 0; g < L.n_groups; ++g) {
            scale = fmax(scale, fabs(ratio[L.group_rep[g]] * z[L.alpha_unknown]));
        }
        if (norm < 1e-7 * scale + 1e-9) {
            converged = true;
            break;
        }
        for (int j = 0; j < n; ++j) {
            double zj = z[j];
            double h = j == L.alpha_unknown ? 1e-3 : (j >= L.bearing_unknown0 ? 1e-9 : 1e-7);
            z[j] = zj + h;
            if (preload_residual(s, &L, ratio, z, y, ydot, res1) != 0) {
                snprintf(msg, msg_size, "initial state: model evaluation failed");
                return DCT_ERR_SOLVER;
            }
            for (int k = 0; k < n; ++k) {
                jac[k * n + j] = (res1[k] - res0[k]) / h;
            }
            z[j] = zj;
        }
        for (int k = 0; k < n; ++k) {
            res0[k] = -res0[k];
        }
        if (preload_solve_scaled(n, jac, res0) != 0) {
            if (s->opt.replay) { // the record's own start: its commands engage no clutch
                snprintf(msg, msg_size,
                         "initial state: the recorded clutch commands at the record's start engage no clutch that "
                         "holds the driveline: expected the off-going clutch engaged before the shift command");
                return DCT_ERR_VALUE;
            }
            snprintf(msg, msg_size,
                     "initial state: the static preload system is singular "
                     "(a body is not held by any spring?)");
            return DCT_ERR_SINGULAR;
        }
        double step = 1.0, trial_norm = INFINITY;
        for (int halving = 0; halving < 20; ++halving, step *= 0.5) {
            for (int k = 0; k < n; ++k) {
                trial[k] = z[k] + step * res0[k];
            }
            trial_norm = preload_norm(s, &L, ratio, trial, y, ydot, res1);
            if (trial_norm < norm) {
                break;
            }
        }
        if (!(trial_norm < norm)) {
            break; // no descent along the Newton direction: the best iterate is z
        }
        memcpy(z, trial, sizeof trial);
        memcpy(res0, res1, sizeof res1);
        norm = trial_norm;
    }
    preload_apply(s, &L, z, y);
    s->preload_alpha = z[L.alpha_unknown];
    if (!converged) {
        snprintf(msg, msg_size,
                 "initial state: the static preload did not converge in %d damped Newton steps "
                 "(largest residual %.3g rad/s^2)",
                 PRELOAD_ITER, norm);
        return DCT_ERR_SOLVER;
    }
    return DCT_OK;
}

/// Turns every body that turns with the vehicle by ratio_i * dtheta_rad (a rigid rotation,
/// dtheta_rad at the vehicle): no spring changes its deflection, every mesh its phase.
static void rotate_rigidly(const dct_model *m, const double *ratio, double dtheta_rad, double *y)
{
    for (int i = 0; i < m->body_count; ++i) {
        if (!isnan(ratio[i])) {
            y[2 * i] += ratio[i] * dtheta_rad;
        }
    }
}

/// Outer solves of the rigid offset (each one preload at the full lash).
#define PRELOAD_OFFSET_ITER 30

/// The full-fidelity preload with the vehicle at angle 0, as the mean solve has it. preload()
/// holds the phase body `ref` instead (a well-conditioned system); this finds, as a 1-D root,
/// the rigid rotation of that solution that leaves the vehicle at 0 again: g(a) = the vehicle's
/// angle after the preload held at the offset a. g(a) - a is bounded (the stiffness ripple), so
/// steps a -= g(a) / slope with a positive slope move towards a root (the secant slope when it
/// lies in [0.1, 10], else 1: near a fold it is ~0 or negative); a sign change is then closed by
/// false position (Illinois). Converged when the fastest mesh phase is within 1e-6 rad of it.
static dct_status preload_vehicle_at_zero(dct_sim *s, double *y, const double *ratio, int ref, char *msg,
                                          size_t msg_size)
{
    const dct_model *m = s->model;
    int veh = m->vehicle_body;
    double phase_rate = 1e-300; // mesh phase per radian of rigid rotation at the vehicle
    for (int k = 0; k < m->mesh_count; ++k) {
        double r = fabs(ratio[m->meshes[k].a]);
        phase_rate = fmax(phase_rate, isnan(r) ? 0.0 : r * m->meshes[k].teeth_a);
    }
    double tol_rad = 1e-6 / phase_rate;
    double a = 0.0, g = y[2 * veh], a_prev = NAN, g_prev = NAN;
    double a_end[2] = {NAN, NAN}, g_end[2] = {NAN, NAN}; // the latest point with g < 0 [0], g > 0 [1]
    int last = -1;
    for (int it = 0; it < PRELOAD_OFFSET_ITER && !(fabs(g) < tol_rad); ++it) {
        int side = g > 0.0;
        if (side == last && !isnan(a_end[!side])) {
            g_end[!side] *= 0.5; // Illinois: the same end twice, so pull the line towards the other
        }
        a_end[side] = a;
        g_end[side] = g;
        last = side;
        double slope = (g - g_prev) / (a - a_prev); // NaN on the first step
        double next = a - g / (slope >= 0.1 && slope <= 10.0 ? slope : 1.0);
        if (!isnan(a_end[0]) && !isnan(a_end[1])) {
            next = a_end[0] - g_end[0] * (a_end[1] - a_end[0]) / (g_end[1] - g_end[0]);
        }
        rotate_rigidly(m, ratio, next - a, y);
        dct_status st = preload(s, y, ratio, ref, s->preload_alpha, msg, msg_size);
        if (st != DCT_OK) {
            return st;
        }
        a_prev = a;
        g_prev = g;
        a = next;
        g = y[2 * veh];
    }
    if (fabs(g) < tol_rad) {
        return DCT_OK;
    }
    snprintf(msg, msg_size,
             "initial state: the preload's rigid offset did not converge in %d solves (vehicle angle %.3g rad)",
             PRELOAD_OFFSET_ITER, g);
    return DCT_ERR_SOLVER;
}

/// Effect states start at rest: actuators at the pressure they are commanded at t = 0,
/// packs at the oil temperature, no intervention.
static void init_effect_states(dct_sim *s, double *y)
{
    if (!s->ctl.active) {
        return;
    }
    double cmd[DCT_MAX_CLUTCHES], eff[DCT_MAX_CLUTCHES];
    dct_control_pressures(s->model, &s->ctl, 0.0, cmd, eff);
    for (int c = 0; c < s->model->clutch_count; ++c) {
        if (s->plant.actuator_index[c] >= 0) {
            y[s->plant.actuator_index[c]] = eff[c];
        }
        if (s->plant.piston_index[c] >= 0) {
            y[s->plant.piston_index[c]] = eff[c];
        }
    }
    dct_sim_init_control(s, y); // dead-time stages at the command, before the preload reads them
}

static dct_status init_state_locked(dct_sim *s, double *y, char *msg, size_t msg_size)
{
    const dct_model *m = s->model;
    for (int i = 0; i < s->plant.n_state; ++i) {
        y[i] = 0.0;
    }
    init_effect_states(s, y);
    if (m->initial.mode == DCT_INITIAL_EXPLICIT || !m->shift.present || m->vehicle_body < 0) {
        for (int i = 0; i < m->body_count; ++i) {
            y[2 * i + 1] = m->bodies[i].initial_speed_radps;
        }
        if (m->engine_body >= 0) {
            double w = y[2 * m->engine_body + 1];
            y[s->plant.engine_torque_index] = dct_engine_map_torque(&m->engine, s->ctl.throttle, w * 30.0 / DCT_PI);
        }
        if (initial_modes(s, y) != 0) {
            snprintf(msg, msg_size, "initial state: locked clutches form a loop");
            return DCT_ERR_SINGULAR;
        }
        return DCT_OK;
    }

    double ratio[DCT_MAX_BODIES];
    dct_model_kinematic_ratios(m, 1u << m->off_going_clutch, m->vehicle_body, ratio);
    double r_w = m->vehicle.wheel_radius_m;
    double j_eff = 0.0;
    for (int i = 0; i < m->body_count; ++i) {
        if (!isnan(ratio[i])) {
            j_eff += m->bodies[i].inertia_kgm2 * ratio[i] * ratio[i];
        }
    }
    double v0;
    if (s->opt.replay && s->opt.replay->initial_vehicle_speed_kmh > 0.0) {
        v0 = s->opt.replay->initial_vehicle_speed_kmh / 3.6; // the recorded start
    } else if (m->initial.vehicle_speed_kmh > 0.0) {
        v0 = m->initial.vehicle_speed_kmh / 3.6;
    } else {
        v0 = s->ctl.upshift_speed_mps;
        for (int it = 0; it < 5; ++it) {
            double w_w = v0 / r_w;
            double w_e = w_w * ratio[m->engine_body];
            double t_e = dct_engine_map_torque(&m->engine, s->ctl.throttle, w_e * 30.0 / DCT_PI);
            double alpha = (t_e * ratio[m->engine_body] - dct_model_road_torque(&m->vehicle, w_w)) / j_eff;
            v0 = s->ctl.upshift_speed_mps - alpha * r_w * m->shift.settle_time_s;
        }
    }
    if (!(v0 > 0.0)) {
        // The car accelerates so hard that it would pass the upshift speed within the
        // settle time from standstill.
        char what[700];
        snprintf(what, sizeof what,
                 "a settle time the vehicle needs to reach the upshift speed %.4g km/h from rest at "
                 "throttle %.4g or less (it would start at %.4g km/h)",
                 s->ctl.upshift_speed_mps * 3.6, s->ctl.throttle, v0 * 3.6);
        dct_model_key_message(&m->settle_time_note, what, msg, msg_size);
        return DCT_ERR_VALUE;
    }
    double w_w = v0 / r_w;
    for (int i = 0; i < m->body_count; ++i) {
        y[2 * i + 1] = isnan(ratio[i]) ? m->bodies[i].initial_speed_radps : ratio[i] * w_w;
    }
    double w_e = y[2 * m->engine_body + 1];
    y[s->plant.engine_torque_index] = dct_engine_map_torque(&m->engine, s->ctl.throttle, w_e * 30.0 / DCT_PI);
    if (initial_modes(s, y) != 0) {
        snprintf(msg, msg_size, "initial state: locked clutches form a loop");
        return DCT_ERR_SINGULAR;
    }
    // The mean-stiffness model is linear in the angles: solve it first, then refine with the
    // full one (mesh harmonics make a Newton start from zero angles diverge).
    bool full = s->plant.full;
    s->plant.full = false;
    // The firing pulses depend on the crank angle and average out: the preload is for the mean torque.
    double firing = s->plant.effects.firing_amplitude_nm, backlash = s->plant.lash_scale;
    s->plant.effects.firing_amplitude_nm = 0.0;
    s->plant.lash_scale = 0.0;
    dct_status st = preload(s, y, ratio, m->vehicle_body, 0.0, msg, msg_size);
    s->plant.full = full;
    // The mean model does not see the mesh phases; the full one does (k(phase), TE): from here the
    // slowest gear keeps the angle the mean solve gave it, and the vehicle's angle is solved.
    // Held at the vehicle instead, the phases would turn with the half shafts' twist, the
    // softest spring of the driveline, against which the stiffness ripple k(phase) d^2 / 2 of a
    // loaded mesh is a periodic potential of larger curvature at high load: folds, several
    // equilibria a mesh period apart, and a Newton step that is a rigid rotation (docs/model.md).
    int ref = full ? preload_phase_body(m, ratio) : m->vehicle_body;
    if (st == DCT_OK && full) {
        st = preload(s, y, ratio, ref, s->preload_alpha, msg, msg_size);
    }
    // Backlash makes the springs flat around zero deflection: grow it in steps (continuation),
    // each Newton solve starting from the last, instead of starting inside the dead zone.
    bool lash = false;
    for (int g = 0; g < m->mesh_count; ++g) {
        lash = lash || m->meshes[g].backlash_half_m > 0.0;
    }
    for (int k = 1; k <= 4 && st == DCT_OK && lash && backlash > 0.0; ++k) {
        s->plant.lash_scale = backlash * k / 4.0;
        // The intermediate lashes are stepping stones: their best iterate starts the next; the
        // full lash must converge, or the run would start wound up (and burn the preload off in
        // its settling time as a torsional transient).
        dct_status lst = preload(s, y, ratio, ref, s->preload_alpha, msg, msg_size);
        if (k == 4) {
            st = lst;
        }
    }
    if (st == DCT_OK && ref != m->vehicle_body) {
        st = preload_vehicle_at_zero(s, y, ratio, ref, msg, msg_size);
    }
    s->plant.effects.firing_amplitude_nm = firing;
    s->plant.lash_scale = backlash;
    if (st != DCT_OK) {
        return st;
    }
    if (dct_resolve_modes(s, 0.0, y, 0u) != 0) {
        snprintf(msg, msg_size, "initial state: locked clutches form a loop");
        return DCT_ERR_SINGULAR;
    }
    // Checked with the springs preloaded: only now does the clutch carry the engine torque.
    if (s->plant.mode[m->off_going_clutch] != DCT_CLUTCH_LOCKED && s->opt.replay) {
        // A replay drives the clutch with the record's command, not holding_pressure_bar.
        snprintf(msg, msg_size,
                 "initial state: the recorded command of the off-going clutch '%s' at the record's start does not "
                 "hold the recorded engine torque: expected the off-going clutch engaged before the shift command",
                 m->clutches[m->off_going_clutch].name);
        return DCT_ERR_VALUE;
    }
    if (s->plant.mode[m->off_going_clutch] != DCT_CLUTCH_LOCKED) {
        char what[700];
        snprintf(what, sizeof what,
                 "a pressure at which the off-going clutch '%s' holds the driveline torque before the shift",
                 m->clutches[m->off_going_clutch].name);
        dct_model_key_message(&m->holding_pressure_note, what, msg, msg_size);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

/// Adds dw to the speed of every body reachable from `body` through shafts alone.
static void shift_shaft_group(const dct_model *m, int body, double dw, double *y)
{
    bool seen[DCT_MAX_BODIES] = {false};
    int stack[DCT_MAX_BODIES], n = 0;
    stack[n++] = body;
    seen[body] = true;
    while (n > 0) {
        int b = stack[--n];
        y[2 * b + 1] += dw;
        for (int k = 0; k < m->shaft_count; ++k) {
            int o = m->shafts[k].a == b ? m->shafts[k].b : m->shafts[k].b == b ? m->shafts[k].a : -1;
            if (o >= 0 && !seen[o]) {
                seen[o] = true;
                stack[n++] = o;
            }
        }
    }
}

dct_status dct_init_state(dct_sim *s, double *y, char *msg, size_t msg_size)
{
    if (s->plant.friction_mode != DCT_FRICTION_REGULARISED) {
        return init_state_locked(s, y, msg, msg_size);
    }
    // The regularised law carries torque only with slip: solve the preload with the clutches
    // locked (the event model), then give each locked clutch the slip at which tanh carries the
    // torque it held, w = w_reg atanh(T / (mu F R)), on its input side's shaft group. Started
    // with no slip, the clutch would carry nothing and the driveline would unwind (docs/model.md).
    s->plant.friction_mode = DCT_FRICTION_EVENTS;
    s->opt.friction_mode = DCT_FRICTION_EVENTS;
    dct_status st = init_state_locked(s, y, msg, msg_size);
    double slip[DCT_MAX_CLUTCHES] = {0};
    const dct_model *m = s->model;
    if (st == DCT_OK && dct_sim_eval(s, 0.0, y, NULL) == 0) {
        for (int c = 0; c < m->clutch_count; ++c) {
            double cap =
                dct_friction_mu(&s->plant.friction[c], 0.0, NULL) * s->out.clutch_force_n[c] * m->clutches[c].arm_m;
            if (s->plant.mode[c] == DCT_CLUTCH_LOCKED && cap > 0.0) {
                double share = s->out.clutch_torque[c] / cap;
                if (!(fabs(share) < 1.0)) {
                    snprintf(msg, msg_size,
                             "initial state: clutch '%s' cannot carry its torque with slip (regularised law)",
                             m->clutches[c].name);
                    st = DCT_ERR_VALUE;
                    break;
                }
                slip[c] = s->opt.regularisation_radps * atanh(share);
            }
        }
    }
    s->plant.friction_mode = DCT_FRICTION_REGULARISED;
    s->opt.friction_mode = DCT_FRICTION_REGULARISED;
    for (int c = 0; st == DCT_OK && c < m->clutch_count; ++c) {
        if (slip[c] != 0.0) {
            shift_shaft_group(m, m->clutches[c].a, -slip[c], y); // w_rel = w_b - w_a
        }
    }
    return st;
}
