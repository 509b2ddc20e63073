// SPDX-License-Identifier: MIT
/// Time signals and lookup tables used by sources, actuators and the controller.
#ifndef DCTCAL_SIGNAL_H
#define DCTCAL_SIGNAL_H

#include <stddef.h>

#include "dctcal/problem.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Value of a signal at time t_s (see dct_signal_kind).
double dct_signal_eval(const dct_signal_def *signal, double t_s);

/// Piecewise-linear interpolation of y(x) on an increasing axis, clamped at the ends.
double dct_interp1(const double *x, const double *y, size_t n, double xq);

/// Engine map torque (N m) at a throttle (0..1) and speed (rpm): bilinear on the
/// map's throttle rows and speed axis, clamped at the table edges (eq. 1).
double dct_engine_map_torque(const dct_engine_def *engine, double throttle, double speed_rpm);

#ifdef __cplusplus
}
#endif

#endif
