// SPDX-License-Identifier: MIT
/// Helpers for the tests that read what a command wrote: a whole file as text, whether a text
/// prints a non-finite number, and removing the files of one synthetic recording.
#ifndef DCTCAL_TESTS_REPORT_TEXT_H
#define DCTCAL_TESTS_REPORT_TEXT_H

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <strings.h>
#include <unistd.h>

/// The whole file as a NUL-terminated string (free it), NULL when it cannot be read.
static inline char *report_slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    if (s) s[n] = '\0';
    fclose(f);
    return s;
}

static inline bool report_is_word(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}

/// Whether the text holds a printed non-finite number ("inf", "nan" as a word, any case).
static inline bool report_has_non_finite(const char *s)
{
    for (const char *p = s; *p; ++p) {
        if (p != s && report_is_word(p[-1])) continue;
        if ((strncasecmp(p, "inf", 3) == 0 || strncasecmp(p, "nan", 3) == 0) && !report_is_word(p[3])) return true;
    }
    return false;
}

/// Removes PREFIX.csv, PREFIX.json and PREFIX.truth.json (what dct_synth_write made).
static inline void report_unlink_synth(const char *prefix)
{
    static const char *const ext[] = {".csv", ".json", ".truth.json"};
    for (int e = 0; e < 3; ++e) {
        char path[600];
        snprintf(path, sizeof path, "%s%s", prefix, ext[e]);
        unlink(path);
    }
}

#endif
