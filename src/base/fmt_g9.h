// SPDX-License-Identifier: MIT
/// printf's "%.9g" without printf: the trace writer's number format, ~10x faster than glibc's
/// multi-precision conversion and byte-identical to it (tests/test_fmt_g9.c compares both).
#ifndef DCTCAL_BASE_FMT_G9_H
#define DCTCAL_BASE_FMT_G9_H

#include <stddef.h>

enum {
    DCT_FMT_G9_MAX = 32 ///< bytes a formatted number needs at most, NUL included
};

/// Writes x as snprintf(buf, DCT_FMT_G9_MAX, "%.9g", x) would; returns the length.
/// Non-finite values, near-ties of the 9th digit and extreme exponents go to snprintf.
size_t dct_format_g9(double x, char *buf);

#endif
