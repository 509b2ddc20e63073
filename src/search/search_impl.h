// SPDX-License-Identifier: MIT
/// Private part of the search module: the run context every method drives, the
/// method type object of the registry, and the shared evaluation helpers.
#ifndef DCTCAL_SEARCH_IMPL_H
#define DCTCAL_SEARCH_IMPL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "dctcal/search.h"

/// State of one run, owned by dct_search_run (or the gradient helpers).
typedef struct dct_search_ctx {
    const dct_search_problem *problem; ///< borrowed
    const dct_search_def *def;         ///< borrowed
    dct_search_cache *cache;           ///< borrowed or owned (owns_cache)
    bool owns_cache;
    dct_evalstore *store;   ///< borrowed, may be NULL
    dct_search_result *res; ///< borrowed: counters, best, trials
    size_t trials_capacity;
    bool record_trials;     ///< false for the gradient helpers
    double t0_s;            ///< monotonic start time
    unsigned max_evals;     ///< effective budget of real evaluations
    bool stopped;           ///< budget or wall time reached: no more real evaluations
    size_t stage_limit;     ///< 0, or requests (n_evals + n_cache_hits) ending the stage
    bool stage_stopped;     ///< the stage limit refused a real evaluation
    dct_search_phase phase; ///< phase stamped on new trials
    bool have_last;         ///< one-entry memo: a repeated request for the same x
    dct_eval last;          ///< (f then g at one point) is not a new request
    bool nomem;             ///< an allocation failed during the run
    /// Noise-tied stop of a stage (dct_search_def.noise_stop): 0 = off, else the requests
    /// without a gain above the noise that end the stage.
    unsigned stall_window;
    size_t stall_since;  ///< requests (n_evals + n_cache_hits) at the last gain above the noise
    bool stall_have_ref; ///< stall_ref holds the best at the last gain
    bool stall_hit;      ///< the noise-tied stop ended a stage
    dct_eval stall_ref;
} dct_search_ctx;

/// A method type: registry entry. `run` drives ctx through dct_search_ctx_request and
/// fills ctx->res->final, ->method_status and, on its own error, ->stop_reason.
typedef struct dct_search_method {
    dct_search_method_info info;
    /// Checks method-specific parameters (suffix = text after the prefix).
    dct_status (*validate)(const char *suffix, const dct_search_def *def, const dct_search_problem *problem, char *msg,
                           size_t msg_size);
    dct_status (*run)(dct_search_ctx *ctx, const char *suffix);
} dct_search_method;

/// Offset of a dct_search_def field, for the parameter tables of the method files.
#define DCT_SEARCH_OFF(field) offsetof(dct_search_def, field)

extern const dct_search_method dct_search_method_grid;
extern const dct_search_method dct_search_method_grid_levels;
extern const dct_search_method dct_search_method_nlopt_default;
extern const dct_search_method dct_search_method_nlopt_named;
extern const dct_search_method dct_search_method_ipopt;

/// Sets up a context (no allocation except a private cache when cache == NULL).
dct_status dct_search_ctx_init(dct_search_ctx *ctx, const dct_search_problem *problem, const dct_search_def *def,
                               dct_search_cache *cache, dct_evalstore *store, dct_search_result *res);
/// Releases what dct_search_ctx_init acquired.
void dct_search_ctx_free(dct_search_ctx *ctx);

/// Physical x from normalised u in [0,1]^2 (clamped; u = 1 gives exactly `upper`).
void dct_search_denormalise(const dct_search_problem *problem, const double u[DCT_SEARCH_DIM],
                            double x[DCT_SEARCH_DIM]);
/// Normalised u from physical x.
void dct_search_normalise(const dct_search_problem *problem, const double x[DCT_SEARCH_DIM], double u[DCT_SEARCH_DIM]);

/// The one evaluation path: memo, cache, budget / wall-time check, objective call,
/// failure penalty, cache insert, store write, trial list, best tracking.
/// Returns true with *out filled, or false (out untouched) when the point would need
/// a real evaluation but the run is stopped (budget or wall time).
bool dct_search_ctx_request(dct_search_ctx *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out);
/// Starts the noise-tied stop for the next stage (window 0 = off): the stage ends after
/// `window` requests without a gain above the cost's noise, counted from now and the best so far.
void dct_search_stall_start(dct_search_ctx *ctx, unsigned window);
/// Marks the run stopped (first reason wins): no more real evaluations.
void dct_search_ctx_stop(dct_search_ctx *ctx, dct_search_stop_reason why);
/// Same for a normalised point.
bool dct_search_ctx_request_u(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], dct_eval *out);

/// Scaled violation v = sum_i max(0, g_i / scale_i) of a record (0 when feasible).
double dct_search_violation(const dct_search_problem *problem, const dct_eval *e);
/// True if a is a better answer than b (feasible first, then true cost; infeasible by
/// violation). Failed records are worse than every successful one.
bool dct_search_better(const dct_search_problem *problem, const dct_eval *a, const dct_eval *b);
/// Same ordering on smooth_cost (Ipopt's starting point).
bool dct_search_better_smooth(const dct_search_problem *problem, const dct_eval *a, const dct_eval *b);

/// Which quantity a finite-difference stencil differentiates.
typedef struct dct_search_fd {
    double f;                                          ///< smooth_cost at u
    double g[DCT_SEARCH_CONSTRAINTS];                  ///< g_i / scale_i at u
    double df[DCT_SEARCH_DIM];                         ///< d smooth_cost / d u_j
    double dg[DCT_SEARCH_CONSTRAINTS][DCT_SEARCH_DIM]; ///< d (g_i / scale_i) / d u_j
} dct_search_fd;

/// Central differences in normalised coordinates with step h of smooth_cost and the
/// scaled constraints at u (second-order one-sided within h of a bound). Returns
/// DCT_OK, DCT_ERR_TIMEOUT if the run stopped, or the status of a failed stencil point.
dct_status dct_search_fd_gradient(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], double h, dct_search_fd *out);

/// A store key field (problem name, stage label): non-empty, no '|' (it separates the
/// fields of a key) and no control character.
bool dct_search_label_ok(const char *s);

/// snprintf into res->method_status, appending after what is there ("; " separated).
void dct_search_status_append(dct_search_result *res, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/// Whether name is an algorithm name of the linked NLopt (search_nlopt.c).
bool dct_search_nlopt_name_ok(const char *name);

#endif
