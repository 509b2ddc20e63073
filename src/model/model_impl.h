// SPDX-License-Identifier: MIT
/// Private model helpers shared by the simulator modules.
#ifndef DCTCAL_MODEL_IMPL_H
#define DCTCAL_MODEL_IMPL_H

#include <math.h>

#include "dctcal/model.h"

// The loader enforces these limits (problem.h), so a loaded problem always fits.
#define DCT_MAX_CLUTCHES DCT_PROBLEM_MAX_CLUTCHES
#define DCT_MAX_BODIES   DCT_PROBLEM_MAX_BODIES
/// Angle and speed of every body, bearing x/y and their rates, engine torque, PID and
/// intervention lag, and per clutch an actuator (pressure and rate) and a pack temperature;
/// then the coordinated controller's 4 states (DCT_CONTROL_STATES, control.h: wheel and
/// off-going hub speed filters, two integrators) and per clutch its dead-time stage (docs/effects.md).
#define DCT_MAX_STATE (DCT_MAX_BODIES * 6 + 3 + DCT_MAX_CLUTCHES * 3 + 4 + DCT_MAX_CLUTCHES)
#define DCT_PI        3.14159265358979323846

/// Kinematic speed ratios w_i / w_reference of every body when the clutches in
/// `locked_mask` are locked and all elastic elements rigid; NAN where unreachable.
void dct_model_kinematic_ratios(const dct_model *m, unsigned locked_mask, int reference, double *ratio);

/// Road load of eq. (38) at wheel speed w (rad/s), as a torque on the wheel body (N m): the
/// one definition the right-hand side, the initial state and the load-time climbing check
/// share. Without the inertial F_j term (the vehicle mass is part of the wheel body's
/// inertia); rolling resistance smoothed near standstill (tanh over 0.05 m/s) so that it
/// changes sign continuously. Inline: the right-hand side calls it at every evaluation.
static inline double dct_model_road_torque(const dct_model_vehicle *v, double w_radps)
{
    double speed = w_radps * v->wheel_radius_m;
    double normal = v->mass_kg * v->gravity_m_s2;
    double rolling = normal * v->rolling_resistance_coefficient * v->cos_grade * tanh(speed / 0.05);
    double aero = 0.5 * v->air_density_kg_m3 * v->drag_coefficient * v->frontal_area_m2 * speed * fabs(speed);
    double grade = normal * v->sin_grade;
    return (rolling + aero + grade) * v->wheel_radius_m;
}

#endif
