// SPDX-License-Identifier: MIT
/// "%.9g" by scaling into [1e8, 1e9) in long double (64-bit mantissa: one rounding of at most
/// 2^-64 relative, with an exact power of ten up to 1e27) and rounding half to even. A scaled
/// value within 1e-9 of a half-integer could round either way after that error, so those go to
/// snprintf, which rounds the exact binary value: the result is always printf's.
#include "base/fmt_g9.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

enum {
    G9_DIGITS = 9,
    G9_POW10_EXACT = 27 ///< 10^27 < 2^64 * 2^27: exactly representable in long double
};

static size_t fallback(double x, char *buf)
{
    int n = snprintf(buf, DCT_FMT_G9_MAX, "%.9g", x);
    return n > 0 ? (size_t)n : 0;
}

static long double pow10_exact(int k)
{
    long double p = 1.0L;
    for (int i = 0; i < k; ++i) {
        p *= 10.0L;
    }
    return p;
}

/// |x| scaled by 10^(8 - e10) into (about) [1e8, 1e9); false when the power is not exact.
static int scale_into(double ax, int e10, long double *scaled)
{
    int k = G9_DIGITS - 1 - e10;
    if (k > G9_POW10_EXACT || -k > G9_POW10_EXACT) {
        return 0;
    }
    *scaled = k >= 0 ? (long double)ax * pow10_exact(k) : (long double)ax / pow10_exact(-k);
    return 1;
}

/// Strips trailing zeros of a fraction (and the point when nothing is left).
static size_t strip_zeros(char *buf, size_t n, size_t point)
{
    while (n > point + 1 && buf[n - 1] == '0') {
        --n;
    }
    if (n == point + 1) {
        --n;
    }
    buf[n] = '\0';
    return n;
}

size_t dct_format_g9(double x, char *buf)
{
    if (!isfinite(x)) {
        return fallback(x, buf);
    }
    if (x == 0.0) {
        return (size_t)(signbit(x) ? snprintf(buf, DCT_FMT_G9_MAX, "-0") : snprintf(buf, DCT_FMT_G9_MAX, "0"));
    }
    double ax = fabs(x);
    int e10 = (int)floor(log10(ax));
    long double scaled = 0.0L;
    if (!scale_into(ax, e10, &scaled)) {
        return fallback(x, buf);
    }
    if (scaled >= 1e9L) { // log10 rounded up across a power of ten
        ++e10;
        if (!scale_into(ax, e10, &scaled)) return fallback(x, buf);
    } else if (scaled < 1e8L) {
        --e10;
        if (!scale_into(ax, e10, &scaled)) return fallback(x, buf);
    }
    long double frac = scaled - floorl(scaled);
    if (fabsl(frac - 0.5L) < 1e-9L) {
        return fallback(x, buf); // a (near-)tie: printf decides on the exact value
    }
    uint64_t m = (uint64_t)rintl(scaled);
    if (m >= 1000000000u) { // rounded up to 10^9
        m /= 10u;
        ++e10;
    }
    char d[G9_DIGITS];
    for (int i = G9_DIGITS - 1; i >= 0; --i) {
        d[i] = (char)('0' + (int)(m % 10u));
        m /= 10u;
    }
    size_t n = 0;
    if (x < 0.0) buf[n++] = '-';
    if (e10 < -4 || e10 >= G9_DIGITS) { // %e style: d.dddddddde+XX
        buf[n++] = d[0];
        size_t point = n;
        buf[n++] = '.';
        memcpy(buf + n, d + 1, G9_DIGITS - 1);
        n = strip_zeros(buf, n + G9_DIGITS - 1, point);
        int ae = e10 < 0 ? -e10 : e10;
        n += (size_t)snprintf(buf + n, DCT_FMT_G9_MAX - n, "e%c%02d", e10 < 0 ? '-' : '+', ae);
        return n;
    }
    if (e10 >= 0) { // integer digits, then the fraction
        memcpy(buf + n, d, (size_t)e10 + 1);
        n += (size_t)e10 + 1;
        size_t point = n;
        buf[n++] = '.';
        size_t rest = (size_t)(G9_DIGITS - 1 - e10);
        memcpy(buf + n, d + e10 + 1, rest);
        return strip_zeros(buf, n + rest, point);
    }
    buf[n++] = '0'; // 0.000ddddddddd
    size_t point = n;
    buf[n++] = '.';
    for (int i = 0; i < -e10 - 1; ++i) buf[n++] = '0';
    memcpy(buf + n, d, G9_DIGITS);
    return strip_zeros(buf, n + G9_DIGITS, point);
}
