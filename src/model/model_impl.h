// SPDX-License-Identifier: MIT
/// Private model helpers shared by the simulator modules.
#ifndef DCTCAL_MODEL_IMPL_H
#define DCTCAL_MODEL_IMPL_H

#include "dctcal/model.h"

// The loader enforces these limits (problem.h), so a loaded problem always fits.
#define DCT_MAX_CLUTCHES DCT_PROBLEM_MAX_CLUTCHES
#define DCT_MAX_BODIES DCT_PROBLEM_MAX_BODIES
/// Angle and speed of every body, bearing x/y and their rates, engine torque, PID and
/// intervention lag, and per clutch an actuator (pressure and rate) and a pack temperature.
#define DCT_MAX_STATE (DCT_MAX_BODIES * 6 + 3 + DCT_MAX_CLUTCHES * 3)
#define DCT_PI 3.14159265358979323846

/// Kinematic speed ratios w_i / w_reference of every body when the clutches in
/// `locked_mask` are locked and all elastic elements rigid; NAN where unreachable.
void dct_model_kinematic_ratios(const dct_model *m, unsigned locked_mask, int reference, double *ratio);

/// Road load of eq. (38) at wheel speed w (rad/s), as a torque on the wheel body (N m).
double dct_model_road_torque(const dct_problem *p, double w_radps);

#endif
