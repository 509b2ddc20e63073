// SPDX-License-Identifier: MIT
/// The "sensor view" of a simulation trace: what a vehicle data recorder would have
/// logged. The simulator's fine trace (output grid of ~1e-4 s, paper section 3: "the
/// solver sample time ... is shorter than the sample time of the speed sensor") is
/// low-pass filtered by the recorder's anti-alias filter and sampled at its rate, so a
/// simulated trace can be compared with measured data on equal terms (docs/metrics.md,
/// "Sensor view").
#ifndef DCTCAL_SENSOR_H
#define DCTCAL_SENSOR_H

#include <stdbool.h>

#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// True for a column that holds an integer-like state (name ending in "_state" or
/// "_phase", e.g. "even_state", "shift_phase"): such a column is sampled, never
/// filtered. `name` may be NULL (false).
bool dct_sensor_column_is_state(const char *name);

/// Resamples `fine` like a data recorder and returns a new trace in *out (owned by
/// the caller, free with dct_trace_destroy) with the same columns in the same order.
///
/// - Grid: the fine trace is assumed to be on a uniform output grid plus event rows.
///   The grid interval dt is the median of the positive successive differences of
///   "time_s"; a row is a grid row when its time is within 1e-3*dt of t0 + k*dt (t0 =
///   the first row's time) and it is the first row with that k. Event rows (a
///   repeated time stamp, or an instant between grid points) are skipped for
///   filtering. The filter rate is 1/dt refined over the whole grid span.
/// - Filter: causal 2nd-order Butterworth low-pass, cutoff `cutoff_hz`, designed by
///   the bilinear transform with pre-warping (K = tan(pi*fc*dt)), so its exact
///   magnitude is 1/sqrt(1 + (tan(pi*f*dt)/tan(pi*fc*dt))^4): -3 dB exactly at fc.
///   It starts in steady state at the first grid value (no start-up transient for a
///   signal that was constant before the trace begins).
/// - Sampling: sample instants k/sample_hz (absolute multiples of the sample period)
///   inside [first grid time, last grid time]; the output "time_s" is k/sample_hz.
///   A filtered column's value at an instant is the linear interpolation of the
///   filtered signal between the bracketing grid rows. A state column
///   (dct_sensor_column_is_state) takes the raw value of the last row (event rows
///   included) at or before the instant.
///
/// Returns DCT_ERR_VALUE (and *out = NULL) for a non-finite or non-positive rate,
/// cutoff_hz >= sample_hz/2 or >= half the fine grid rate, a trace without "time_s"
/// or with fewer than 2 rows, time stamps that are non-finite or decreasing, a grid
/// with a missing instant, or no sample instant inside the trace span;
/// DCT_ERR_NOMEM when out of memory.
dct_status dct_sensor_view(const dct_trace *fine, double sample_hz, double cutoff_hz, dct_trace **out);

#ifdef __cplusplus
}
#endif

#endif
