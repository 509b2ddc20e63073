// SPDX-License-Identifier: MIT
/// dct_format_g9 is byte-identical to snprintf's "%.9g" (the trace.csv format): random bit
/// patterns over every exponent, decimal-looking values (the ties and near-ties of the 9th
/// digit), integers, powers of ten and two, and the special values.
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "base/fmt_g9.h"
#include "check.h"

static long mismatches = 0;

static void same(double x)
{
    char want[64], got[DCT_FMT_G9_MAX];
    snprintf(want, sizeof want, "%.9g", x);
    size_t n = dct_format_g9(x, got);
    ++check_count;
    if (strcmp(want, got) != 0 || n != strlen(want)) {
        if (++mismatches <= 10) {
            fprintf(stderr, "%.17g: printf \"%s\", dct_format_g9 \"%s\" (%zu)\n", x, want, got, n);
        }
        ++check_failures;
    }
}

static uint64_t state = 0x9e3779b97f4a7c15u; // splitmix64, fixed seed: the same values every run

static uint64_t next_u64(void)
{
    uint64_t z = (state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    return z ^ (z >> 31);
}

int main(void)
{
    const double specials[] = {0.0,         -0.0,          INFINITY,     -INFINITY,   NAN,         DBL_MIN,
                               DBL_MAX,     -DBL_MAX,      DBL_TRUE_MIN, 1.0,         -1.0,        0.5,
                               1e-4,        9.99999999e-5, 1e9,          999999999.0, 999999999.5, 123456788.5,
                               123456789.5, 1e-5,          0.1,          0.2,         0.3,         1.0 / 3.0};
    for (size_t i = 0; i < sizeof specials / sizeof specials[0]; ++i) same(specials[i]);
    for (int e = -330; e <= 310; ++e) {
        same(pow(10.0, e));
        same(nextafter(pow(10.0, e), 0.0));
        same(nextafter(pow(10.0, e), INFINITY));
        same(ldexp(1.0, e));
    }
    for (long i = 0; i < 300000; ++i) { // every finite bit pattern is fair game
        uint64_t u = next_u64();
        double x;
        memcpy(&x, &u, sizeof x);
        if (isfinite(x)) same(x);
    }
    for (long i = 0; i < 300000; ++i) { // trace-like magnitudes: 1e-6 .. 1e6, both signs
        double mant = (double)(next_u64() >> 11) * 0x1p-53;
        int e = (int)(next_u64() % 13) - 6;
        same((next_u64() & 1 ? -1.0 : 1.0) * mant * pow(10.0, e));
    }
    for (long i = 0; i < 300000; ++i) { // short decimals and 10-digit ones: ties of the 9th digit
        long k = (long)(next_u64() % 20000000000u) - 10000000000;
        same((double)k);
        same((double)k / 1e3);
        same((double)k / 1e9);
        same((double)k * 0.5 + 0.5);
    }
    return check_report("test_fmt_g9");
}
