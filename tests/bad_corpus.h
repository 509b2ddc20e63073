// SPDX-License-Identifier: MIT
/// The bad-input corpora (tests/bad_problems, tests/bad_measured) share one format: an
/// expected.tsv of "file<TAB>status<TAB>message substring" lines ('#' comments). This reads
/// it, hands every case to the test, and answers whether a file is listed.
#ifndef DCTCAL_TESTS_BAD_CORPUS_H
#define DCTCAL_TESTS_BAD_CORPUS_H

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

/// Reads dir/expected.tsv into tsv (NUL-terminated); false if it cannot be opened.
static bool corpus_read(const char *dir, char *tsv, size_t size)
{
    char tsv_path[256];
    snprintf(tsv_path, sizeof tsv_path, "%s/expected.tsv", dir);
    FILE *f = fopen(tsv_path, "rb");
    CHECK(f != NULL);
    if (f == NULL) {
        return false;
    }
    size_t len = fread(tsv, 1, size - 1, f);
    fclose(f);
    tsv[len] = '\0';
    return true;
}

/// True when file_name starts a line of the tsv text, followed by a tab.
static bool corpus_lists(const char *tsv_text, const char *file_name)
{
    size_t n = strlen(file_name);
    for (const char *s = strstr(tsv_text, file_name); s != NULL; s = strstr(s + 1, file_name)) {
        if ((s == tsv_text || s[-1] == '\n') && s[n] == '\t') {
            return true;
        }
    }
    return false;
}

/// Calls each(path, status, substring, user) for every case line of tsv (dir/file as the
/// path); a malformed line is a failed check. Returns the number of cases.
static unsigned corpus_each(const char *dir, const char *tsv,
                            void (*each)(const char *path, const char *status, const char *substring, void *user),
                            void *user)
{
    static char copy[1 << 16];
    snprintf(copy, sizeof copy, "%s", tsv);
    unsigned cases = 0;
    char *save = NULL;
    for (char *line = strtok_r(copy, "\n", &save); line != NULL; line = strtok_r(NULL, "\n", &save)) {
        if (line[0] == '#' || line[0] == '\0') {
            continue;
        }
        char *status = strchr(line, '\t');
        char *substring = status != NULL ? strchr(status + 1, '\t') : NULL;
        CHECK(substring != NULL);
        if (substring == NULL) {
            fprintf(stderr, "expected.tsv: malformed line: %s\n", line);
            continue;
        }
        *status++ = '\0';
        *substring++ = '\0';
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, line);
        ++cases;
        each(path, status, substring, user);
    }
    return cases;
}

#endif
