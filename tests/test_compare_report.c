// SPDX-License-Identifier: MIT
// compare's report under --set and --resume (docs/search.md §7.4: a stored point counts against
// the budget the first time it is asked for):
//  - --set grid_n / grid_m other than the problem's dense_grid: the surface is laid out on the
//    grid that ran (the whole run was lost to a gnuplot error);
//  - the "Made by" budget is the one in force (--set max_evals), not the problem's;
//  - a --resume of a finished comparison reports the same evaluations and "to 1 %" figures as
//    the run it resumes (it reported 0 evaluations and "never");
//  - sweep's maps and summary show the grid that ran, and a grid cut short writes nothing.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "cli_run.h"

#define PROBLEM "problems/sedan_dct6.yaml"

static char tmp[256];
static char out[65536];

/// The method rows of compare.md with the wall-time column (the 7th) cut out.
static char *method_rows(const char *md_path)
{
    char *md = cli_read_text(md_path, NULL);
    if (!md) return NULL;
    size_t cap = strlen(md) + 1, used = 0;
    char *rows = calloc(cap, 1);
    for (char *line = strtok(md, "\n"); rows && line; line = strtok(NULL, "\n")) {
        if (strncmp(line, "| grid", 6) != 0 && strncmp(line, "| nlopt", 7) != 0 && strncmp(line, "| ipopt", 7) != 0)
            continue;
        int bar = 0;
        for (const char *c = line; *c; ++c) {
            if (*c == '|') ++bar;
            if (bar != 7 || *c == '|') rows[used++] = *c;
        }
        rows[used++] = '\n';
    }
    free(md);
    return rows;
}

int main(void)
{
    if (!cli_temp_dir(tmp, sizeof tmp, "compare_report")) return 1;
    // The default problem on its early stage, with a 2 x 2 dense grid in the file.
    CHECK(cli_runf(out, sizeof out,
                   "sed -e 's#^  dense_grid: \\[25, 25\\]#  dense_grid: [2, 2]#' -e "
                   "'s#^  label_map: sedan_dct6.labels.yaml#  label_map: %s/problems/sedan_dct6.labels.yaml#' %s > "
                   "%s/p.yaml && grep -q 'dense_grid: \\[2, 2\\]' %s/p.yaml",
                   DCTCAL_SOURCE_DIR, PROBLEM, tmp, tmp) == 0);
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "%s compare %s/p.yaml --out %s/c --stages early --fidelity fast --set grid_n=3 --set grid_m=3 --set "
             "max_evals=6 --threads 2 --quiet",
             DCTCAL_BINARY, tmp, tmp);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    char md[320], png[320];
    snprintf(md, sizeof md, "%s/c/compare.md", tmp);
    snprintf(png, sizeof png, "%s/c/surface_early.png", tmp);
    CHECK(cli_exists(png));
    char *text = cli_read_text(md, NULL);
    CHECK(text && strstr(text, "(budget 6 evaluations per search"));
    free(text);
    // "never" in compare.csv is an empty field, as "-" in compare.md: no "0" in that column.
    char csvp[320];
    snprintf(csvp, sizeof csvp, "%s/c/compare.csv", tmp);
    char *csv = cli_read_text(csvp, NULL);
    CHECK(csv && strstr(csv, ",evaluations_to_1pct,"));
    for (char *line = csv ? strtok(csv, "\n") : NULL; line; line = strtok(NULL, "\n")) {
        const char *f = line;
        for (int c = 0; c < 11 && f; ++c) f = strchr(f + 1, ','); // the 12th column
        CHECK(f && strncmp(f, ",0,", 3) != 0);
    }
    free(csv);
    char *first = method_rows(md);
    CHECK(first && strstr(first, "| grid |") && strstr(first, "| ipopt |"));
    char resumed[2100];
    snprintf(resumed, sizeof resumed, "%s --resume", cmd);
    CHECK(cli_run_timed(resumed, out, sizeof out) == 0);
    char *again = method_rows(md);
    CHECK(first && again && strcmp(first, again) == 0);
    if (first && again && strcmp(first, again) != 0) fprintf(stderr, "first:\n%s\nresumed:\n%s\n", first, again);
    free(first);
    free(again);

    // sweep, likewise: the maps and the summary show the grid that ran (--set grid_n=3 over
    // --grid 2x2: 3 x 2), and a grid a budget cuts short writes nothing and says so.
    snprintf(cmd, sizeof cmd, "%s sweep %s --fidelity fast --threads 2 --grid 2x2 --set grid_n=3 --out %s/s",
             DCTCAL_BINARY, PROBLEM, tmp);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 0);
    CHECK(strstr(out, "3x2 sweep of early") != NULL);
    char dat[320];
    snprintf(dat, sizeof dat, "%s/s/sweep_grid.dat", tmp);
    char *grid = cli_read_text(dat, NULL);
    size_t cells = 0;
    for (char *line = grid ? strtok(grid, "\n") : NULL; line; line = strtok(NULL, "\n")) cells += line[0] != '#';
    CHECK(cells == 6);
    free(grid);
    snprintf(cmd, sizeof cmd, "%s sweep %s --fidelity fast --threads 1 --grid 2x2 --set max_evals=1 --out %s/cut",
             DCTCAL_BINARY, PROBLEM, tmp);
    CHECK(cli_run_timed(cmd, out, sizeof out) == 1);
    CHECK(strstr(out, "the sweep stopped after 1 of the 2x2 grid's 4 points (budget): nothing written") != NULL);
    snprintf(dat, sizeof dat, "%s/cut/sweep.csv", tmp);
    CHECK(!cli_exists(dat));
    cli_remove_tree(tmp);
    return check_report("test_compare_report");
}
