// SPDX-License-Identifier: MIT
/// The batch's dependency graph: which searches seed which (docs/calibration.md, "Warm
/// starts"). It is a function of the points alone, so the tables never depend on the thread
/// count, the timing or (with MPI) the ranks.
///
/// Shape, chosen for a short critical path on few cores: the median torque level's coarse
/// wave (every DCT_CALIB_GRAPH_STRIDE-th search along life, the last included) searches
/// cold; the entries between two coarse ones start from those two; every other level's
/// entry starts from the same life entry one level nearer the median level and, between its
/// own coarse entries, from those too. On the default problem (3 levels x 9 searches) the
/// longest chain is three searches: median coarse -> other level's coarse -> between.
#include "dctcal/calibrate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/// Life position of a point (km): its life_km, or its stage's midpoint.
static double position_km(const dct_problem *p, const dct_calib_point *pt)
{
    if (!isnan(pt->life_km)) {
        return pt->life_km;
    }
    for (unsigned f = 0; f < p->friction_count; ++f) {
        for (unsigned s = 0; s < p->frictions[f].stage_count; ++s) {
            const dct_friction_stage_def *st = &p->frictions[f].stages[s];
            if (strcmp(st->name, pt->stage) == 0) {
                return 0.5 * (st->life_start_km + st->life_end_km);
            }
        }
    }
    return 0.0;
}

static unsigned level_of(const dct_calib_task *t)
{
    return t->point.has_level ? t->point.level : 0u;
}

/// Whether a task's search takes seeds: a calibration's task (the batch's method, not a
/// method of its own as `compare` gives each, which compares methods from cold), "nlopt",
/// warm_start on.
static bool warm_enabled(const dct_calib_batch *b, const dct_calib_task *t)
{
    if (t->method) {
        return false;
    }
    const char *m = b->method;
    dct_search_def def;
    char msg[256];
    if (dct_calib_search_def(b->problem, m, b->fidelity, &def, msg, sizeof msg) != DCT_OK ||
        dct_calib_apply_settings(&def, b->settings, b->setting_count, msg, sizeof msg) != DCT_OK) {
        return false; // the search itself reports the bad setting
    }
    return def.warm_start && strcmp(def.method, "nlopt") == 0;
}

typedef struct graph_work {
    const dct_calib_task *tasks;
    size_t n;
    const double *pos;
    const bool *runs;
    const bool *coarse;
} graph_work;

static bool same_point(const dct_calib_point *a, const dct_calib_point *b)
{
    return strcmp(a->stage, b->stage) == 0 && (a->stage[0] || memcmp(&a->life_km, &b->life_km, sizeof a->life_km) == 0);
}

/// The searching task at `level` for task k's point: the same point when it searches there,
/// else the one whose position is nearest (lowest index on ties); (size_t)-1 when none.
static size_t nearest_at_level(const graph_work *w, unsigned level, size_t k)
{
    size_t best = (size_t)-1;
    double pos = w->pos[k];
    for (size_t j = 0; j < w->n; ++j) {
        if (!w->runs[j] || level_of(&w->tasks[j]) != level) continue;
        if (same_point(&w->tasks[j].point, &w->tasks[k].point)) return j;
        if (best == (size_t)-1 || fabs(w->pos[j] - pos) < fabs(w->pos[best] - pos)) best = j;
    }
    return best;
}

/// The coarse searching task at the task's own level just below (dir -1) or above (+1) it in
/// position; (size_t)-1 if none.
static size_t coarse_neighbour(const graph_work *w, size_t k, int dir)
{
    size_t best = (size_t)-1;
    unsigned level = level_of(&w->tasks[k]);
    for (size_t j = 0; j < w->n; ++j) {
        if (j == k || !w->runs[j] || !w->coarse[j] || level_of(&w->tasks[j]) != level) continue;
        double d = (w->pos[j] - w->pos[k]) * dir;
        if (d < 0.0 || (d == 0.0 && (dir < 0) != (j < k))) continue;
        if (best == (size_t)-1 || fabs(w->pos[j] - w->pos[k]) < fabs(w->pos[best] - w->pos[k])) best = j;
    }
    return best;
}

static void add_edge(dct_calib_task *t, size_t from)
{
    if (from == (size_t)-1 || t->warm_from_count >= DCT_CALIB_WARM_MAX) return;
    for (unsigned i = 0; i < t->warm_from_count; ++i) {
        if (t->warm_from[i] == from) return;
    }
    t->warm_from[t->warm_from_count++] = from;
}

/// Marks each level's coarse wave: sorted by position (index on ties), every stride-th
/// searching task and the last.
static void mark_coarse(const graph_work *w, bool *coarse)
{
    for (size_t k = 0; k < w->n; ++k) {
        if (!w->runs[k]) continue;
        unsigned level = level_of(&w->tasks[k]);
        size_t rank = 0, count = 0;
        for (size_t j = 0; j < w->n; ++j) {
            if (!w->runs[j] || level_of(&w->tasks[j]) != level) continue;
            ++count;
            bool before = j < k; // ties: the lower index first
            if (w->pos[j] < w->pos[k] || (before && w->pos[j] == w->pos[k])) ++rank;
        }
        coarse[k] = rank % DCT_CALIB_GRAPH_STRIDE == 0 || rank + 1 == count;
    }
}

void dct_calib_graph(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count)
{
    for (size_t k = 0; k < task_count; ++k) {
        tasks[k].warm_from_count = 0;
    }
    double *pos = calloc(task_count ? task_count : 1, sizeof *pos);
    bool *runs = calloc(task_count ? task_count : 1, sizeof *runs);
    bool *coarse = calloc(task_count ? task_count : 1, sizeof *coarse);
    unsigned *levels = calloc(task_count ? task_count : 1, sizeof *levels);
    if (!pos || !runs || !coarse || !levels) {
        free(pos);
        free(runs);
        free(coarse);
        free(levels);
        return; // no graph: every search starts cold, as without warm starts
    }
    size_t level_count = 0;
    for (size_t k = 0; k < task_count; ++k) {
        pos[k] = position_km(b->problem, &tasks[k].point);
        runs[k] = tasks[k].same_as < 0 && warm_enabled(b, &tasks[k]);
        unsigned l = level_of(&tasks[k]);
        size_t i = 0;
        while (i < level_count && levels[i] != l) ++i;
        if (i == level_count && runs[k]) {
            // insertion into the sorted list of distinct levels
            size_t at = level_count++;
            while (at > 0 && levels[at - 1] > l) {
                levels[at] = levels[at - 1];
                --at;
            }
            levels[at] = l;
        }
    }
    graph_work w = {tasks, task_count, pos, runs, coarse};
    mark_coarse(&w, coarse);
    size_t median = level_count ? (level_count - 1) / 2 : 0;
    for (size_t k = 0; k < task_count; ++k) {
        if (!runs[k]) continue;
        size_t li = 0;
        while (li < level_count && levels[li] != level_of(&tasks[k])) ++li;
        if (li != median) {
            // The same life entry one level nearer the median level.
            unsigned toward = levels[li > median ? li - 1 : li + 1];
            add_edge(&tasks[k], nearest_at_level(&w, toward, k));
        }
        if (!coarse[k]) {
            add_edge(&tasks[k], coarse_neighbour(&w, k, -1));
            add_edge(&tasks[k], coarse_neighbour(&w, k, +1));
        }
    }
    free(pos);
    free(runs);
    free(coarse);
    free(levels);
}
