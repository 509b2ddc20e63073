// SPDX-License-Identifier: MIT
/// The strict decimal-number grammar (decimal.h).
#include "decimal.h"

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

/// Advances *i over digits, returning how many.
static size_t skip_digits(const char *s, size_t len, size_t *i)
{
    size_t n = 0;
    while (*i < len && is_digit(s[*i])) {
        ++*i;
        ++n;
    }
    return n;
}

bool dct_decimal_syntax_ok(const char *s, size_t len)
{
    size_t i = 0;
    if (i < len && (s[i] == '+' || s[i] == '-')) {
        ++i;
    }
    size_t digits = skip_digits(s, len, &i);
    if (i < len && s[i] == '.') {
        ++i;
        digits += skip_digits(s, len, &i);
    }
    if (digits == 0) {
        return false;
    }
    if (i < len && (s[i] == 'e' || s[i] == 'E')) {
        ++i;
        if (i < len && (s[i] == '+' || s[i] == '-')) {
            ++i;
        }
        if (skip_digits(s, len, &i) == 0) {
            return false;
        }
    }
    return i == len;
}
