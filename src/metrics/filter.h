// SPDX-License-Identifier: MIT
/// Zero-phase second-order Butterworth filters of a uniformly sampled series (docs/metrics.md,
/// "Filters"): one bilinear, pre-warped section (the sensor view's design) run forward, then
/// backward, so the magnitude is |H|^2 and the phase is zero.
#ifndef DCTCAL_METRICS_FILTER_H
#define DCTCAL_METRICS_FILTER_H

#include <stddef.h>

#include "dctcal/status.h"

typedef enum dct_filter_kind {
    DCT_FILTER_LOWPASS,
    DCT_FILTER_HIGHPASS,
    DCT_FILTER_KIND_COUNT
} dct_filter_kind;

/// Filters x[0..n) in place at sample interval dt_s with corner cutoff_hz (0 < cutoff <
/// 1/(2 dt)), padded at both ends by `pad` samples of odd reflection (2 x[0] - x[k]) so the
/// ends start settled. DCT_ERR_VALUE for a bad corner or n < 2, DCT_ERR_NOMEM.
dct_status dct_filter_zero_phase(double *x, size_t n, dct_filter_kind kind, double cutoff_hz, double dt_s, size_t pad);

/// Magnitude of the zero-phase filter at f_hz: |H|^2 = 1 / (1 + r^4), r = tan(pi f dt) / tan(pi fc dt)
/// for the low-pass and its inverse for the high-pass (the bilinear Butterworth, exactly).
double dct_filter_zero_phase_gain(dct_filter_kind kind, double cutoff_hz, double dt_s, double f_hz);

#endif
