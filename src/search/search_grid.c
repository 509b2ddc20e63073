// SPDX-License-Identifier: MIT
/// Grid methods: "grid" (dense N x M uniform grid over the bounds, bounds included) and
/// "grid:levels" (the paper's 3 x 3 design: given values per axis). Every point is
/// evaluated (until the budget or the wall time stops the run); the best feasible
/// point is reported.
#include <stdio.h>
#include <stdlib.h>

#include "search/search_impl.h"

static const dct_search_param grid_params[] = {
    {"grid_n", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(grid_n), 2, 10000, "", "points along x0 (bounds included)"},
    {"grid_m", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(grid_m), 2, 10000, "", "points along x1 (bounds included)"},
};

static const dct_search_param levels_params[] = {
    {"levels_x0", DCT_SEARCH_PARAM_LEVELS, DCT_SEARCH_OFF(levels_x0), 0, DCT_SEARCH_MAX_LEVELS, "x0 units",
     "x0 levels; empty = 1/6, 1/2, 5/6 of the range"},
    {"levels_x1", DCT_SEARCH_PARAM_LEVELS, DCT_SEARCH_OFF(levels_x1), 0, DCT_SEARCH_MAX_LEVELS, "x1 units",
     "x1 levels; empty = 1/6, 1/2, 5/6 of the range"},
};

/// Visits values0 x values1 (x0 outer, x1 inner). Returns the number of points visited.
static size_t visit(dct_search_ctx *ctx, const double *values0, size_t n0, const double *values1, size_t n1)
{
    size_t done = 0;
    ctx->phase = DCT_SEARCH_PHASE_GRID;
    for (size_t i = 0; i < n0; ++i) {
        for (size_t j = 0; j < n1; ++j) {
            double x[DCT_SEARCH_DIM] = {values0[i], values1[j]};
            dct_eval e;
            if (!dct_search_ctx_request(ctx, x, &e)) return done;
            ++done;
        }
    }
    return done;
}

static void finish(dct_search_ctx *ctx, size_t done, size_t total)
{
    dct_search_result *r = ctx->res;
    r->final = r->best;
    dct_search_status_append(r, "evaluated %zu of %zu grid points", done, total);
}

static dct_status grid_run(dct_search_ctx *ctx, const char *suffix)
{
    (void)suffix;
    const dct_search_def *d = ctx->def;
    const dct_search_problem *p = ctx->problem;
    // Points come from u = i / (N - 1) through the shared denormalisation, so a grid
    // node and any other method's point at the same u have the same cache key.
    double *v0 = malloc(sizeof(double) * d->grid_n), *v1 = malloc(sizeof(double) * d->grid_m);
    if (!v0 || !v1) {
        free(v0);
        free(v1);
        return DCT_ERR_NOMEM;
    }
    for (unsigned i = 0; i < d->grid_n; ++i) {
        double u[DCT_SEARCH_DIM] = {(double)i / (double)(d->grid_n - 1), 0.0}, x[DCT_SEARCH_DIM];
        dct_search_denormalise(p, u, x);
        v0[i] = x[0];
    }
    for (unsigned j = 0; j < d->grid_m; ++j) {
        double u[DCT_SEARCH_DIM] = {0.0, (double)j / (double)(d->grid_m - 1)}, x[DCT_SEARCH_DIM];
        dct_search_denormalise(p, u, x);
        v1[j] = x[1];
    }
    size_t total = (size_t)d->grid_n * d->grid_m;
    size_t done = visit(ctx, v0, d->grid_n, v1, d->grid_m);
    free(v0);
    free(v1);
    finish(ctx, done, total);
    return DCT_OK;
}

/// Levels of one axis: the given values, or 1/6, 1/2, 5/6 of the range.
static size_t axis_levels(const dct_search_problem *p, int axis, const dct_search_levels *lv,
                          double out[DCT_SEARCH_MAX_LEVELS])
{
    if (lv->count > 0) {
        for (unsigned i = 0; i < lv->count; ++i) out[i] = lv->value[i];
        return lv->count;
    }
    static const double frac[3] = {1.0 / 6.0, 0.5, 5.0 / 6.0};
    for (int i = 0; i < 3; ++i) {
        double u[DCT_SEARCH_DIM] = {frac[i], frac[i]}, x[DCT_SEARCH_DIM];
        dct_search_denormalise(p, u, x);
        out[i] = x[axis];
    }
    return 3;
}

static dct_status levels_validate(const char *suffix, const dct_search_def *def, const dct_search_problem *p, char *msg,
                                  size_t msg_size)
{
    (void)suffix;
    for (int axis = 0; axis < DCT_SEARCH_DIM; ++axis) {
        const dct_search_levels *lv = axis == 0 ? &def->levels_x0 : &def->levels_x1;
        for (unsigned i = 0; i < lv->count; ++i) {
            if (i > 0 && !(lv->value[i] > lv->value[i - 1])) { // a map's cells need ordered, distinct levels
                if (msg && msg_size)
                    snprintf(msg, msg_size,
                             "search parameter \"levels_x%d\": value %u = %g after %g: expected strictly increasing "
                             "values",
                             axis, i, lv->value[i], lv->value[i - 1]);
                return DCT_ERR_VALUE;
            }
            if (!(lv->value[i] >= p->lower[axis] && lv->value[i] <= p->upper[axis])) {
                if (msg && msg_size)
                    snprintf(msg, msg_size,
                             "search parameter \"levels_x%d\": value %u = %g: expected a value inside the bounds "
                             "[%g, %g]",
                             axis, i, lv->value[i], p->lower[axis], p->upper[axis]);
                return DCT_ERR_VALUE;
            }
        }
    }
    return DCT_OK;
}

static dct_status levels_run(dct_search_ctx *ctx, const char *suffix)
{
    (void)suffix;
    const dct_search_problem *p = ctx->problem;
    double v0[DCT_SEARCH_MAX_LEVELS], v1[DCT_SEARCH_MAX_LEVELS];
    size_t n0 = axis_levels(p, 0, &ctx->def->levels_x0, v0);
    size_t n1 = axis_levels(p, 1, &ctx->def->levels_x1, v1);
    size_t done = visit(ctx, v0, n0, v1, n1);
    finish(ctx, done, n0 * n1);
    return DCT_OK;
}

const dct_search_method dct_search_method_grid = {
    .info = {.name = "grid",
             .takes_suffix = false,
             .summary = "dense N x M uniform grid over the bounds (default 25 x 25), best feasible point",
             .params = grid_params,
             .param_count = sizeof grid_params / sizeof grid_params[0]},
    .validate = NULL,
    .run = grid_run,
};

const dct_search_method dct_search_method_grid_levels = {
    .info = {.name = "grid:levels",
             .takes_suffix = false,
             .summary = "the paper's 3 x 3 design: levels_x0 x levels_x1, best feasible point",
             .params = levels_params,
             .param_count = sizeof levels_params / sizeof levels_params[0]},
    .validate = levels_validate,
    .run = levels_run,
};
