// SPDX-License-Identifier: MIT
/// dct_sincos (src/base/sincos.h) against libm: 2 x 10^6 angles over the range it reduces
/// itself (uniform, and clustered at multiples of pi/2 where the reduction cancels most),
/// and its libm fall-back beyond. |sin|, |cos| <= 1, so an absolute error of 4.5e-16 is
/// within 2 ulp of 1 and a few ulp near the extrema.
#include <math.h>
#include <stdint.h>

#include "base/sincos.h"
#include "check.h"

static uint64_t state = 0x9e3779b97f4a7c15u;

static double uniform(void) // xorshift64*, [0, 1)
{
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return (double)((state * 0x2545f4914f6cdd1du) >> 11) * 0x1.0p-53;
}

static double worst = 0.0;

static void compare(double x)
{
    double s, c;
    dct_sincos(x, &s, &c);
    double e = fmax(fabs(s - sin(x)), fabs(c - cos(x)));
    if (!(e <= worst)) {
        worst = e;
    }
}

int main(void)
{
    const double limit = 1647099.0; // where dct_sincos hands over to libm
    for (int i = 0; i < 1000000; ++i) {
        compare((2.0 * uniform() - 1.0) * limit);
    }
    for (int i = 0; i < 1000000; ++i) { // within 1e-6 of k pi/2
        double k = floor((2.0 * uniform() - 1.0) * 1.0e6);
        compare(k * (M_PI / 2.0) + (2.0 * uniform() - 1.0) * 1e-6);
    }
    printf("worst absolute error against libm: %.3g\n", worst);
    CHECK(worst < 4.5e-16);
    // Small angles: sin x = x to the last bit, cos x = 1.
    double s, c;
    dct_sincos(1e-300, &s, &c);
    CHECK(s == 1e-300 && c == 1.0);
    dct_sincos(0.0, &s, &c);
    CHECK(s == 0.0 && !signbit(s) && c == 1.0);
    dct_sincos(-0.0, &s, &c); // sin(-0) = -0, as libm
    CHECK(s == 0.0 && signbit(s) && c == 1.0);
    // The quadrants, exactly at their centres.
    dct_sincos(M_PI, &s, &c);
    CHECK(fabs(s - sin(M_PI)) < 1e-30 && c == -1.0);
    dct_sincos(-M_PI / 2.0, &s, &c);
    CHECK(s == -1.0 && fabs(c - cos(-M_PI / 2.0)) < 1e-30);
    // Beyond the reduced range, and non-finite input: libm's values.
    dct_sincos(1e7 + 0.3, &s, &c);
    CHECK(s == sin(1e7 + 0.3) && c == cos(1e7 + 0.3));
    dct_sincos(NAN, &s, &c);
    CHECK(isnan(s) && isnan(c));
    dct_sincos(INFINITY, &s, &c);
    CHECK(isnan(s) && isnan(c));
    return check_report("test_sincos");
}
