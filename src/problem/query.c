// SPDX-License-Identifier: MIT
// Queries on a loaded problem (problem.h): elements by name, stages, run length, the
// upshift speed. Validation uses them too, so they stand apart from the entry point.
#include <math.h>
#include <string.h>

#include "dctcal/interp.h"
#include "problem/problem_impl.h"

int dct_problem_name_index(const void *array, unsigned count, size_t stride, size_t name_offset, const char *name)
{
    if (array == NULL || name == NULL) {
        return -1;
    }
    for (unsigned i = 0; i < count; ++i) {
        const char *n = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        if (n != NULL && strcmp(n, name) == 0) {
            return (int)i;
        }
    }
    return -1;
}

int dct_problem_body_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->bodies, problem->body_count, dct_body_def, name);
}

int dct_problem_clutch_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->clutches, problem->clutch_count, dct_clutch_def, name);
}

int dct_problem_friction_index(const dct_problem *problem, const char *name)
{
    return problem == NULL ? -1 : NAME_INDEX(problem->frictions, problem->friction_count, dct_friction_def, name);
}

static bool friction_has_stage(const dct_friction_def *f, const char *stage)
{
    for (unsigned s = 0; s < f->stage_count; ++s) {
        if (strcmp(f->stages[s].name, stage) == 0) {
            return true;
        }
    }
    return false;
}

double dct_problem_longest_run_s(const dct_problem *problem)
{
    const dct_shift_def *s = problem->shift;
    // A synchronised run lasts max(post-shift time, shuffle window) after t_sync, and t_sync
    // is confirmed by the give-up time (docs/metrics.md, "Synchronisation").
    double after = s->post_shift_time_s > problem->metrics.shuffle_window_s ? s->post_shift_time_s
                                                                            : problem->metrics.shuffle_window_s;
    return 4.0 * s->settle_time_s + s->max_shift_time_s + after;
}

bool dct_problem_has_stage(const dct_problem *problem, const char *stage)
{
    if (problem == NULL || stage == NULL) {
        return false;
    }
    if (problem->clutch_count == 0) {
        for (unsigned i = 0; i < problem->friction_count; ++i) {
            if (friction_has_stage(&problem->frictions[i], stage)) {
                return true;
            }
        }
        return false;
    }
    for (unsigned c = 0; c < problem->clutch_count; ++c) {
        int f = dct_problem_friction_index(problem, problem->clutches[c].friction);
        if (f < 0 || !friction_has_stage(&problem->frictions[f], stage)) {
            return false;
        }
    }
    return true;
}

double dct_problem_upshift_speed_kmh(const dct_problem *problem)
{
    const dct_shift_def *s = problem != NULL ? problem->shift : NULL;
    if (s == NULL || s->schedule_throttle_count == 0) {
        return NAN;
    }
    return dct_interp1(s->schedule_throttle, s->schedule_speed_kmh, s->schedule_throttle_count, s->throttle);
}
