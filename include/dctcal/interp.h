// SPDX-License-Identifier: MIT
/// Piecewise-linear interpolation on a table: the generic numerics under the engine map,
/// the shift schedule, replayed and measured signals and the pressure profiles.
#ifndef DCTCAL_INTERP_H
#define DCTCAL_INTERP_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/// Piecewise-linear interpolation of y(x) on an increasing axis x[0..n) (n >= 1), clamped
/// at the ends: y[0] for xq <= x[0], y[n-1] for xq >= x[n-1].
double dct_interp1(const double *x, const double *y, size_t n, double xq);

/// Where xq falls on axis x, for several tables on the same axis: dct_interp1_on gives each
/// table's value, bit-identical to dct_interp1, with the search done once.
typedef struct dct_interp1_point {
    size_t i; ///< lower node
    double w; ///< weight of node i + 1; 0 at a clamped end (then i is that end)
} dct_interp1_point;

dct_interp1_point dct_interp1_locate(const double *x, size_t n, double xq);
double dct_interp1_on(const double *y, dct_interp1_point p);

#ifdef __cplusplus
}
#endif

#endif
