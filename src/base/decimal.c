// SPDX-License-Identifier: MIT
/// The strict decimal-number grammar (decimal.h).
#include "base/decimal.h"

#include <string.h>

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

bool dct_decimal_names_nonzero(const char *s, size_t len)
{
    for (size_t i = 0; i < len && s[i] != 'e' && s[i] != 'E'; ++i) {
        if (s[i] >= '1' && s[i] <= '9') {
            return true;
        }
    }
    return false;
}

bool dct_decimal_is_negative_zero(const char *s, size_t len)
{
    return len > 0 && s[0] == '-' && !dct_decimal_names_nonzero(s, len);
}

const char *dct_text_shown(char *out, size_t cap, const char *s, size_t len, size_t max_src)
{
    static const char hex[] = "0123456789abcdef";
    size_t take = len < max_src ? len : max_src;
    if (take < len) {
        while (take > 0 && ((unsigned char)s[take] & 0xC0u) == 0x80u) {
            --take; // back off to a UTF-8 character boundary
        }
    }
    size_t o = 0;
    for (size_t i = 0; i < take && o + 8 < cap; ++i) {
        unsigned char c = (unsigned char)s[i];
        if (c == '\n' || c == '\r' || c == '\t') {
            out[o++] = '\\';
            out[o++] = c == '\n' ? 'n' : (c == '\r' ? 'r' : 't');
        } else if (c < 0x20u || c == 0x7Fu) {
            out[o++] = '\\';
            out[o++] = 'x';
            out[o++] = hex[c >> 4];
            out[o++] = hex[c & 0xFu];
        } else {
            out[o++] = (char)c;
        }
    }
    if (take < len && o + 3 < cap) {
        memcpy(out + o, "...", 3);
        o += 3;
    }
    out[o] = '\0';
    return out;
}
