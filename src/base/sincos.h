// SPDX-License-Identifier: MIT
/// Private: sine and cosine of one angle, for the mesh phases (teeth x shaft angle) that every
/// full-fidelity right-hand side needs four of. glibc's sincos was 13 % of a full-fidelity
/// shift (results/bench_simulate.md); this one reduces by pi/2 in three exact parts
/// (Cody-Waite: each part has 33 significant bits, so k x part is exact for |k| < 2^20) and
/// evaluates the Taylor series to x^17 (sine) and x^16 (cosine) on |r| <= pi/4, where the
/// first omitted term is below 1e-18. Error within a few ulp of the exact values
/// (tests/test_sincos.c checks 2 x 10^6 angles against libm). Beyond |x| = 2^19 pi, where
/// k x part would round, it falls back to libm.
#ifndef DCTCAL_BASE_SINCOS_H
#define DCTCAL_BASE_SINCOS_H

#include <math.h>

static inline void dct_sincos(double x, double *sin_x, double *cos_x)
{
    const double two_over_pi = 0.6366197723675814;
    const double pio2_1 = 0x1.921fb54400000p+0;  // pi/2, the first 33 bits
    const double pio2_2 = 0x1.0b4611a600000p-34; // the next 33
    const double pio2_3 = 0x1.3198a2e037073p-69; // the rest, rounded
    if (!(fabs(x) < 1647099.0) || x == 0.0) {    // 2^20 pi/2 (rounded down), NaN, infinity; 0 keeps its sign
        *sin_x = sin(x);
        *cos_x = cos(x);
        return;
    }
    const double k = nearbyint(x * two_over_pi);
    const double r = ((x - k * pio2_1) - k * pio2_2) - k * pio2_3;
    const double r2 = r * r;
    const double s =
        r + r * r2 *
                (-1.0 / 6.0 +
                 r2 * (8.333333333333333e-03 +
                       r2 * (-1.984126984126984e-04 +
                             r2 * (2.7557319223985893e-06 +
                                   r2 * (-2.505210838544172e-08 +
                                         r2 * (1.6059043836821613e-10 +
                                               r2 * (-7.647163731819816e-13 + r2 * 2.8114572543455206e-15)))))));
    const double c =
        1.0 + r2 * (-0.5 + r2 * (4.1666666666666664e-02 +
                                 r2 * (-1.388888888888889e-03 +
                                       r2 * (2.48015873015873e-05 +
                                             r2 * (-2.755731922398589e-07 +
                                                   r2 * (2.08767569878681e-09 + r2 * (-1.1470745597729725e-11 +
                                                                                      r2 * 4.779477332387385e-14)))))));
    switch ((long long)k & 3) { // the quadrant; & 3 is k mod 4 for negative k too
    case 0:
        *sin_x = s;
        *cos_x = c;
        break;
    case 1:
        *sin_x = c;
        *cos_x = -s;
        break;
    case 2:
        *sin_x = -s;
        *cos_x = -c;
        break;
    default:
        *sin_x = -c;
        *cos_x = s;
        break;
    }
}

#endif
