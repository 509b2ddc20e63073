// SPDX-License-Identifier: MIT
/// The batch's dependency graph (dct_calib_graph, docs/calibration.md "Warm starts") on the
/// default problem's points at its three torque levels: acyclic, within DCT_CALIB_WARM_MAX,
/// edges only between searching tasks, the same whatever the thread count, a critical path
/// of three searches (median level's coarse wave, another level's coarse wave, the entries
/// between), no edge to or from a task with a method of its own, and no edge at all when warm
/// starts are off.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dctcal/calibrate.h"

/// Longest chain of searches ending at task k (1 = no warm_from), or 0 on a cycle.
static unsigned depth(const dct_calib_task *tasks, size_t k, unsigned *memo, unsigned char *mark)
{
    if (mark[k] == 2) return memo[k];
    if (mark[k] == 1) return 0; // on the current path: a cycle
    mark[k] = 1;
    unsigned d = 1;
    for (unsigned i = 0; i < tasks[k].warm_from_count; ++i) {
        unsigned di = depth(tasks, tasks[k].warm_from[i], memo, mark);
        if (di == 0) return 0;
        if (di + 1 > d) d = di + 1;
    }
    mark[k] = 2;
    memo[k] = d;
    return d;
}

static void graph_should_be_fixed_by_the_points(void)
{
    dct_problem *p = NULL;
    dct_problem_error err;
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &p, &err) == DCT_OK);
    if (!p) return;
    dct_model *m = dct_model_create(p, NULL, 0);
    dct_calib_level *levels = NULL;
    size_t level_count = 0;
    char msg[256];
    CHECK(dct_calib_levels_make(p, m, &levels, &level_count, msg, sizeof msg) == DCT_OK);
    CHECK(level_count == 3);
    dct_calib_point *points = NULL;
    size_t n_points = 0;
    CHECK(dct_calib_points(p, &points, &n_points) == DCT_OK);
    size_t n = level_count * n_points;
    dct_calib_task *a = calloc(n, sizeof *a), *b = calloc(n, sizeof *b);
    for (size_t l = 0; l < level_count; ++l) {
        for (size_t k = 0; k < n_points; ++k) {
            dct_calib_point_at_level(p, &points[k], (unsigned)l, &levels[l], &a[l * n_points + k].point);
        }
    }
    // Every task searches (no sharing), so the graph spans all 3 x 16 points.
    for (size_t k = 0; k < n; ++k) {
        a[k].same_as = -1;
        b[k] = a[k];
    }
    // Warm starts are off by default (docs/calibration.md): this graph is the switched-on one.
    const char *on[] = {"warm_start=true"};
    dct_calib_batch batch = {.problem = p, .model = m, .threads = 1, .settings = on, .setting_count = 1};
    dct_calib_graph(&batch, a, n);
    batch.threads = 2;
    dct_calib_graph(&batch, b, n);
    unsigned *memo = calloc(n, sizeof *memo);
    unsigned char *mark = calloc(n, 1);
    unsigned longest = 0, edges = 0, cold = 0;
    for (size_t k = 0; k < n; ++k) {
        CHECK(a[k].warm_from_count <= DCT_CALIB_WARM_MAX);
        CHECK(a[k].warm_from_count == b[k].warm_from_count);
        CHECK(memcmp(a[k].warm_from, b[k].warm_from, a[k].warm_from_count * sizeof a[k].warm_from[0]) == 0);
        for (unsigned i = 0; i < a[k].warm_from_count; ++i) {
            CHECK(a[k].warm_from[i] < n && a[k].warm_from[i] != k);
            CHECK(a[a[k].warm_from[i]].same_as < 0);
        }
        edges += a[k].warm_from_count;
        cold += a[k].warm_from_count == 0;
        unsigned d = depth(a, k, memo, mark);
        CHECK(d > 0); // acyclic
        if (d > longest) longest = d;
    }
    printf("graph: %zu tasks, %u edges, %u cold, longest chain %u\n", n, edges, cold, longest);
    // Cold: the median level's coarse wave, ranks 0, 4, 8, 12 and the last of its 16.
    CHECK(cold == 5);
    CHECK(longest == 3);
    // A shared task takes no seeds and seeds nobody.
    a[1].same_as = 0;
    dct_calib_graph(&batch, a, n);
    CHECK(a[1].warm_from_count == 0);
    for (size_t k = 0; k < n; ++k) {
        for (unsigned i = 0; i < a[k].warm_from_count; ++i) CHECK(a[k].warm_from[i] != 1);
    }
    // A task with a method of its own (compare: one task per method) searches cold.
    a[2].method = "nlopt";
    dct_calib_graph(&batch, a, n);
    CHECK(a[2].warm_from_count == 0);
    for (size_t k = 0; k < n; ++k) {
        for (unsigned i = 0; i < a[k].warm_from_count; ++i) CHECK(a[k].warm_from[i] != 2);
    }
    a[2].method = NULL;
    // Warm starts off (a setting like `--set warm_start=false`): no edge.
    const char *off[] = {"warm_start=false"};
    batch.settings = off;
    batch.setting_count = 1;
    dct_calib_graph(&batch, a, n);
    for (size_t k = 0; k < n; ++k) CHECK(a[k].warm_from_count == 0);
    free(memo);
    free(mark);
    free(a);
    free(b);
    free(points);
    dct_calib_levels_free(levels, level_count);
    dct_model_destroy(m);
    dct_problem_free(p);
}

int main(void)
{
    graph_should_be_fixed_by_the_points();
    return check_report("test_graph");
}
