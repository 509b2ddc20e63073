// SPDX-License-Identifier: MIT
/// A writer's folder holds only the names it declares: the list a command checks against its
/// inputs before it runs (e.g. dct_identify_result_names) must not drift from what is written.
#ifndef DCTCAL_TESTS_FOLDER_CHECK_H
#define DCTCAL_TESTS_FOLDER_CHECK_H

#include <dirent.h>
#include <stdio.h>
#include <string.h>

/// How many entries of dir (besides . and ..) are not in the NULL-terminated names; each one
/// is printed.
static int folder_unlisted(const char *dir, const char *const *names)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    int unlisted = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
        int listed = 0;
        for (size_t i = 0; names[i] && !listed; ++i) listed = strcmp(names[i], e->d_name) == 0;
        if (!listed) {
            fprintf(stderr, "%s: %s is written but not in the writer's result list\n", dir, e->d_name);
            ++unlisted;
        }
    }
    closedir(d);
    return unlisted;
}

#endif
