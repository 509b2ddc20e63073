// SPDX-License-Identifier: MIT
#include "dctcal/interp.h"

/// Index i with x[i] <= xq < x[i+1], for x[0] < xq < x[n-1]. That index is unique on a
/// non-decreasing axis, so any search that finds it gives the same result as bisection. The
/// replayed recordings (1 kHz, thousands of samples, read three times per right-hand side) are
/// uniform, so the index their spacing predicts is tried first, then its neighbours; only when
/// both miss does the bisection run, on the half-open range the misses have left.
static size_t bracket(const double *x, size_t n, double xq)
{
    size_t lo = 0, hi = n - 1;
    double pos = (xq - x[0]) / (x[n - 1] - x[0]) * (double)(n - 1);
    if (pos >= 0.0 && pos < (double)(n - 1)) { // false for NaN
        size_t g = (size_t)pos;
        for (size_t k = g > 0 ? g - 1 : 0; k <= g + 1 && k + 1 < n; ++k) {
            if (x[k] <= xq && xq < x[k + 1]) {
                return k;
            }
        }
    }
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (x[mid] <= xq) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

double dct_interp1(const double *x, const double *y, size_t n, double xq)
{
    return dct_interp1_on(y, dct_interp1_locate(x, n, xq));
}

dct_interp1_point dct_interp1_locate(const double *x, size_t n, double xq)
{
    if (n == 1 || xq <= x[0]) {
        return (dct_interp1_point){0, 0.0};
    }
    if (xq >= x[n - 1]) {
        return (dct_interp1_point){n - 1, 0.0};
    }
    size_t i = bracket(x, n, xq);
    return (dct_interp1_point){i, (xq - x[i]) / (x[i + 1] - x[i])};
}

double dct_interp1_on(const double *y, dct_interp1_point p)
{
    // A clamped end has w = 0 and no node after it: its value exactly.
    return p.w == 0.0 ? y[p.i] : y[p.i] + p.w * (y[p.i + 1] - y[p.i]);
}
