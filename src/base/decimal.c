// SPDX-License-Identifier: MIT
/// The strict decimal-number grammar (decimal.h).
#include "base/decimal.h"
#include "base/utf8.h"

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

/// Length of the valid UTF-8 sequence at s that lies inside s[0..left), else 0 (bounded:
/// the text need not end in a NUL).
static size_t shown_utf8_length(const char *s, size_t left)
{
    unsigned char seq[5] = {0};
    memcpy(seq, s, left < 4 ? left : 4);
    return dct_utf8_sequence(seq);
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
        size_t seq = c >= 0x80u ? shown_utf8_length(s + i, take - i) : 1;
        if (seq > 1) { // a whole valid character, shown as itself
            memcpy(out + o, s + i, seq);
            o += seq;
            i += seq - 1;
        } else if (c == '\n' || c == '\r' || c == '\t') {
            out[o++] = '\\';
            out[o++] = c == '\n' ? 'n' : (c == '\r' ? 'r' : 't');
        } else if (c < 0x20u || c == 0x7Fu || seq == 0) {
            // A control byte or a byte of no valid UTF-8 sequence would reach the terminal raw.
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

const char *dct_path_shown(const char *path)
{
    static _Thread_local char ring[4][4 * 1024 + 8]; // per thread: messages are made on any thread
    static _Thread_local unsigned next = 0;
    char *out = ring[next++ % 4];
    return dct_text_shown(out, sizeof ring[0], path ? path : "", path ? strlen(path) : 0, 1024);
}
