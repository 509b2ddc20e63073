// SPDX-License-Identifier: MIT
/// Zero-phase Butterworth sections for the phenomenon metrics (docs/metrics.md, "Filters").
#include "metrics/filter.h"

#include <math.h>
#include <stdlib.h>

static const double filter_pi = 3.14159265358979323846;

typedef struct biquad {
    double b0, b1, b2, a1, a2;
    double s1, s2;
} biquad;

/// Analog prototype 1/(s^2 + sqrt2 s + 1) (low-pass) or s^2/(...) (high-pass), mapped by
/// s = (1/k)(1 - z^-1)/(1 + z^-1) with k pre-warped so the -3 dB point is at the corner.
static biquad biquad_design(dct_filter_kind kind, double cutoff_hz, double dt_s)
{
    double k = tan(filter_pi * cutoff_hz * dt_s);
    double k2 = k * k;
    double norm = 1.0 / (1.0 + sqrt(2.0) * k + k2);
    biquad f = {0};
    if (kind == DCT_FILTER_LOWPASS) {
        f.b0 = k2 * norm;
        f.b1 = 2.0 * f.b0;
        f.b2 = f.b0;
    } else {
        f.b0 = norm;
        f.b1 = -2.0 * norm;
        f.b2 = norm;
    }
    f.a1 = 2.0 * (k2 - 1.0) * norm;
    f.a2 = (1.0 - sqrt(2.0) * k + k2) * norm;
    return f;
}

/// State of the transposed direct form II at steady state for a constant input x0.
static void biquad_settle(biquad *f, double x0)
{
    double g = (f->b0 + f->b1 + f->b2) / (1.0 + f->a1 + f->a2);
    double y0 = g * x0;
    f->s2 = f->b2 * x0 - f->a2 * y0;
    f->s1 = f->b1 * x0 - f->a1 * y0 + f->s2;
}

static double biquad_step(biquad *f, double x)
{
    double y = f->b0 * x + f->s1;
    f->s1 = f->b1 * x - f->a1 * y + f->s2;
    f->s2 = f->b2 * x - f->a2 * y;
    return y;
}

dct_status dct_filter_zero_phase(double *x, size_t n, dct_filter_kind kind, double cutoff_hz, double dt_s, size_t pad)
{
    if (n < 2 || !(dt_s > 0.0) || !(cutoff_hz > 0.0) || !(cutoff_hz * dt_s < 0.5) || kind < 0 ||
        kind >= DCT_FILTER_KIND_COUNT) {
        return DCT_ERR_VALUE;
    }
    if (pad > n - 1) {
        pad = n - 1; // a reflection cannot reach past the other end
    }
    size_t m = n + 2 * pad;
    double *w = malloc(m * sizeof *w);
    if (w == NULL) {
        return DCT_ERR_NOMEM;
    }
    for (size_t k = 0; k < pad; ++k) {
        w[pad - 1 - k] = 2.0 * x[0] - x[k + 1];
        w[pad + n + k] = 2.0 * x[n - 1] - x[n - 2 - k];
    }
    for (size_t k = 0; k < n; ++k) {
        w[pad + k] = x[k];
    }
    biquad f = biquad_design(kind, cutoff_hz, dt_s);
    biquad_settle(&f, w[0]);
    for (size_t k = 0; k < m; ++k) {
        w[k] = biquad_step(&f, w[k]);
    }
    f = biquad_design(kind, cutoff_hz, dt_s);
    biquad_settle(&f, w[m - 1]);
    for (size_t k = m; k-- > 0;) {
        w[k] = biquad_step(&f, w[k]);
    }
    for (size_t k = 0; k < n; ++k) {
        x[k] = w[pad + k];
    }
    free(w);
    return DCT_OK;
}

double dct_filter_zero_phase_gain(dct_filter_kind kind, double cutoff_hz, double dt_s, double f_hz)
{
    double r = tan(filter_pi * f_hz * dt_s) / tan(filter_pi * cutoff_hz * dt_s);
    if (kind == DCT_FILTER_HIGHPASS) {
        r = 1.0 / r;
    }
    return 1.0 / (1.0 + r * r * r * r);
}
