// SPDX-License-Identifier: MIT
/// The single evaluation path of every search method (cache, budget, penalty, store,
/// trial list, best tracking) and the central-difference derivatives.
#include <assert.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/clock.h"
#include "base/grow.h"
#include "dctcal/evalstore.h"
#include "dctcal/interrupt.h"
#include "search/search_impl.h"

void dct_search_denormalise(const dct_search_problem *p, const double u[DCT_SEARCH_DIM], double x[DCT_SEARCH_DIM])
{
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) {
        // Exact end points: u = 0 and u = 1 map to the bounds themselves, so grid
        // corners, DIRECT centres and resumed runs produce identical cache keys.
        if (!(u[i] > 0.0))
            x[i] = p->lower[i];
        else if (u[i] >= 1.0)
            x[i] = p->upper[i];
        else {
            double v = p->lower[i] + u[i] * (p->upper[i] - p->lower[i]);
            x[i] = v < p->lower[i] ? p->lower[i] : v > p->upper[i] ? p->upper[i] : v;
        }
    }
}

void dct_search_normalise(const dct_search_problem *p, const double x[DCT_SEARCH_DIM], double u[DCT_SEARCH_DIM])
{
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) u[i] = (x[i] - p->lower[i]) / (p->upper[i] - p->lower[i]);
}

dct_status dct_search_ctx_init(dct_search_ctx *ctx, const dct_search_problem *problem, const dct_search_def *def,
                               dct_search_cache *cache, dct_evalstore *store, dct_search_result *res)
{
    memset(ctx, 0, sizeof *ctx);
    ctx->problem = problem;
    ctx->def = def;
    ctx->store = store;
    ctx->res = res;
    ctx->record_trials = true;
    ctx->max_evals = def->stop.max_evals;
    ctx->phase = DCT_SEARCH_PHASE_GRID;
    ctx->t0_s = dct_monotonic_s();
    if (cache) {
        ctx->cache = cache;
    } else {
        ctx->cache = dct_search_cache_create(256);
        if (!ctx->cache) return DCT_ERR_NOMEM;
        ctx->owns_cache = true;
    }
    return DCT_OK;
}

void dct_search_ctx_free(dct_search_ctx *ctx)
{
    if (ctx->owns_cache) dct_search_cache_destroy(ctx->cache);
    ctx->cache = NULL;
}

double dct_search_violation(const dct_search_problem *p, const dct_eval *e)
{
    double v = 0.0;
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) {
        double s = e->g[i] / p->constraint_scale[i];
        if (s > 0.0) v += s;
    }
    return v;
}

static bool better_by(const dct_search_problem *p, const dct_eval *a, const dct_eval *b, bool smooth)
{
    bool aok = a->status == DCT_OK, bok = b->status == DCT_OK;
    if (aok != bok) return aok;
    if (!aok) return false;
    double ca = smooth ? a->smooth_cost : a->cost, cb = smooth ? b->smooth_cost : b->cost;
    if (a->feasible != b->feasible) return a->feasible;
    if (a->feasible) return ca < cb;
    double va = dct_search_violation(p, a), vb = dct_search_violation(p, b);
    if (va != vb) return va < vb;
    return ca < cb;
}

bool dct_search_better(const dct_search_problem *p, const dct_eval *a, const dct_eval *b)
{
    return better_by(p, a, b, false);
}

bool dct_search_better_smooth(const dct_search_problem *p, const dct_eval *a, const dct_eval *b)
{
    return better_by(p, a, b, true);
}

static bool same_bits(const double a[DCT_SEARCH_DIM], const double b[DCT_SEARCH_DIM])
{
    return memcmp(a, b, sizeof(double) * DCT_SEARCH_DIM) == 0;
}

static void append_trial(dct_search_ctx *ctx, const dct_eval *e, bool cache_hit)
{
    if (!ctx->record_trials) return;
    dct_search_result *r = ctx->res;
    dct_search_trial *trials = dct_grow(r->trials, &ctx->trials_capacity, r->n_trials + 1, sizeof *trials, 64);
    if (!trials) {
        ctx->nomem = true; // the run goes on; the list is incomplete
        return;
    }
    r->trials = trials;
    dct_search_trial *t = &r->trials[r->n_trials++];
    t->eval = *e;
    t->cache_hit = cache_hit;
    t->phase = ctx->phase;
}

static void track_best(dct_search_ctx *ctx, const dct_eval *e)
{
    dct_search_result *r = ctx->res;
    if (e->status != DCT_OK) return;
    if (!r->found || dct_search_better(ctx->problem, e, &r->best)) {
        r->best = *e;
        r->found = true;
        r->feasible = e->feasible;
    }
}

static void eval_prefill(dct_eval *e, const double x[DCT_SEARCH_DIM])
{
    memset(e, 0, sizeof *e);
    e->x[0] = x[0];
    e->x[1] = x[1];
    e->hub_speed_std_rpm = NAN;
    e->friction_loss_j = NAN;
    e->shift_time_s = NAN;
    e->cost = NAN;
    e->smooth_cost = NAN;
    e->g[0] = NAN;
    e->g[1] = NAN;
    e->status = DCT_OK;
}

/// Turns a failed evaluation into its documented penalty record.
static void apply_failure(const dct_search_problem *p, dct_eval *e, dct_status st)
{
    e->status = st;
    e->cost = p->failure_cost;
    e->smooth_cost = p->failure_cost;
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i)
        e->g[i] = p->constraint_scale[i]; // one scale unit of violation: infeasible, but not huge
    e->feasible = false;
    if (e->reason[0] == '\0')
        snprintf(e->reason, sizeof e->reason, "%s: %s", dct_status_name(st), dct_status_message(st));
}

static void evaluate(dct_search_ctx *ctx, const double x[DCT_SEARCH_DIM], dct_eval *e)
{
    const dct_search_problem *p = ctx->problem;
    eval_prefill(e, x);
    double t = dct_monotonic_s();
    dct_status st = p->objective(p->ctx, x, e);
    e->wall_s = dct_monotonic_s() - t;
    e->x[0] = x[0]; // the record's key is the requested point, whatever the evaluator did
    e->x[1] = x[1];
    e->reason[DCT_EVAL_REASON_MAX - 1] = '\0';
    if (st != DCT_OK) {
        apply_failure(p, e, st);
    } else if (!isfinite(e->cost) || !isfinite(e->smooth_cost) || !isfinite(e->g[0]) || !isfinite(e->g[1])) {
        snprintf(e->reason, sizeof e->reason,
                 "evaluator returned DCT_OK with a non-finite value: cost %g, smooth_cost %g, g (%g, %g)", e->cost,
                 e->smooth_cost, e->g[0], e->g[1]);
        apply_failure(p, e, DCT_ERR_VALUE);
    } else {
        e->status = DCT_OK;
        e->reason[0] = '\0';
        e->feasible = e->g[0] <= 0.0 && e->g[1] <= 0.0;
    }
}

/// A gain counts when the best becomes feasible, or its cost falls by more than the relative
/// noise of the cost (dct_search_def.cost_noise_rel): a smaller change is no information.
/// Counted in requests, cached or not, so a resumed run stops at the same point.
static void stall_track(dct_search_ctx *ctx)
{
    const dct_search_result *r = ctx->res;
    if (ctx->stall_window == 0 || !r->found) return;
    size_t requests = r->n_evals + r->n_cache_hits;
    const dct_eval *b = &r->best, *ref = &ctx->stall_ref;
    bool gain = !ctx->stall_have_ref || (b->feasible && !ref->feasible) ||
                (b->feasible == ref->feasible &&
                 (b->feasible ? ref->cost - b->cost > ctx->def->cost_noise_rel * fabs(ref->cost)
                              : dct_search_violation(ctx->problem, b) <
                                    (1.0 - ctx->def->cost_noise_rel) * dct_search_violation(ctx->problem, ref)));
    if (gain) {
        ctx->stall_ref = *b;
        ctx->stall_have_ref = true;
        ctx->stall_since = requests;
    }
}

void dct_search_stall_start(dct_search_ctx *ctx, unsigned window)
{
    const dct_search_result *r = ctx->res;
    ctx->stall_window = window;
    ctx->stall_since = r->n_evals + r->n_cache_hits;
    ctx->stall_have_ref = r->found;
    if (r->found) ctx->stall_ref = r->best;
}

void dct_search_ctx_stop(dct_search_ctx *ctx, dct_search_stop_reason why)
{
    if (!ctx->stopped) {
        ctx->stopped = true;
        ctx->res->stop_reason = why;
    }
}

bool dct_search_ctx_request(dct_search_ctx *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out)
{
    assert(isfinite(x[0]) && isfinite(x[1]));
    dct_search_result *r = ctx->res;
    // A method asking f and then g at one point makes one request, not two.
    if (ctx->have_last && same_bits(ctx->last.x, x)) {
        *out = ctx->last;
        return true;
    }
    // A stage share counts requests, cached or not, so that a resumed run (all cache
    // hits) hands over to the next stage at exactly the same point as the first run.
    if (ctx->stage_limit > 0 && r->n_evals + r->n_cache_hits >= ctx->stage_limit) {
        ctx->stage_stopped = true; // this stage's share is used; the run goes on
        return false;
    }
    if (ctx->stall_window > 0 && r->n_evals + r->n_cache_hits >= ctx->stall_since + ctx->stall_window) {
        ctx->stage_stopped = true; // no gain above the cost's noise for a while: the stage ends
        ctx->stall_hit = true;
        return false;
    }
    dct_eval e;
    bool was_preloaded = false;
    if (dct_search_cache_take(ctx->cache, x, &e, &was_preloaded)) {
        if (was_preloaded) {
            // A real evaluation of the interrupted run: the same budget rules apply.
            if (ctx->stopped) return false;
            if (r->n_evals + r->n_resumed >= ctx->max_evals) {
                dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_BUDGET);
                return false;
            }
            ++r->n_resumed;
        }
        ++r->n_cache_hits;
        append_trial(ctx, &e, true);
        track_best(ctx, &e);
    } else {
        if (ctx->stopped) return false;
        if (dct_interrupt_is_set(ctx->problem->interrupt)) {
            dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_INTERRUPTED);
            return false;
        }
        if (r->n_evals + r->n_resumed >= ctx->max_evals) {
            dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_BUDGET);
            return false;
        }
        if (dct_monotonic_s() - ctx->t0_s >= ctx->def->stop.max_wall_s) {
            dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_WALL_TIME);
            return false;
        }
        evaluate(ctx, x, &e);
        ++r->n_evals;
        if (e.status != DCT_OK) ++r->n_failed;
        if (dct_search_cache_insert(ctx->cache, &e) != DCT_OK) ctx->nomem = true;
        // Written as soon as it exists: a kill after this line loses nothing. A failed write
        // stops the search (dct_search_run returns DCT_ERR_IO): going on would compute results
        // that --resume cannot find.
        if (ctx->store && dct_evalstore_put(ctx->store, ctx->problem->name, ctx->problem->stage, &e) != DCT_OK) {
            ++r->n_store_errors;
            dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_ERROR);
        }
        append_trial(ctx, &e, false);
        track_best(ctx, &e);
    }
    stall_track(ctx);
    ctx->last = e;
    ctx->have_last = true;
    *out = e;
    return true;
}

bool dct_search_ctx_request_u(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], dct_eval *out)
{
    double x[DCT_SEARCH_DIM];
    dct_search_denormalise(ctx->problem, u, x);
    return dct_search_ctx_request(ctx, x, out);
}

/// Smooth cost and scaled constraints of one stencil point; DCT_OK or why not.
static dct_status stencil(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], double v[1 + DCT_SEARCH_CONSTRAINTS])
{
    dct_eval e;
    if (!dct_search_ctx_request_u(ctx, u, &e)) return DCT_ERR_TIMEOUT;
    if (e.status != DCT_OK) return e.status;
    v[0] = e.smooth_cost;
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) v[1 + i] = e.g[i] / ctx->problem->constraint_scale[i];
    return DCT_OK;
}

enum {
    FD_NV = 1 + DCT_SEARCH_CONSTRAINTS
};

/// Second-order one-sided difference towards `dir` (+1 or -1) along axis j.
static dct_status one_sided(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], int j, double h, int dir,
                            const double v0[FD_NV], double d[FD_NV])
{
    double u1[DCT_SEARCH_DIM] = {u[0], u[1]}, u2[DCT_SEARCH_DIM] = {u[0], u[1]};
    u1[j] = u[j] + dir * h;
    u2[j] = u[j] + dir * 2.0 * h;
    if (u2[j] < 0.0 || u2[j] > 1.0) return DCT_ERR_VALUE;
    double v1[FD_NV], v2[FD_NV];
    dct_status st = stencil(ctx, u1, v1);
    if (st == DCT_OK) st = stencil(ctx, u2, v2);
    if (st != DCT_OK) return st;
    for (int k = 0; k < FD_NV; ++k) d[k] = dir * (-3.0 * v0[k] + 4.0 * v1[k] - v2[k]) / (2.0 * h);
    return DCT_OK;
}

dct_status dct_search_fd_gradient(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM], double h, dct_search_fd *out)
{
    assert(h > 0.0 && h <= 0.25);
    dct_search_phase saved = ctx->phase;
    double v0[FD_NV];
    dct_status st = stencil(ctx, u, v0);
    ctx->phase = DCT_SEARCH_PHASE_GRADIENT;
    for (int j = 0; j < DCT_SEARCH_DIM && st == DCT_OK; ++j) {
        double d[FD_NV];
        double up[DCT_SEARCH_DIM] = {u[0], u[1]}, um[DCT_SEARCH_DIM] = {u[0], u[1]};
        up[j] = u[j] + h;
        um[j] = u[j] - h;
        dct_status sc = DCT_ERR_VALUE;
        if (um[j] >= 0.0 && up[j] <= 1.0) {
            double vp[FD_NV], vm[FD_NV];
            sc = stencil(ctx, up, vp);
            dct_status sm = sc == DCT_OK ? stencil(ctx, um, vm) : sc;
            if (sc == DCT_OK && sm == DCT_OK) {
                // Divide by the step actually taken (up - um), not by 2h.
                for (int k = 0; k < FD_NV; ++k) d[k] = (vp[k] - vm[k]) / (up[j] - um[j]);
            } else {
                sc = sm != DCT_OK ? sm : sc;
            }
        }
        if (sc == DCT_ERR_TIMEOUT) {
            st = sc;
            break;
        }
        if (sc != DCT_OK) {
            // At a bound, or one side failed: second-order one-sided, inward first.
            int first = u[j] + 2.0 * h <= 1.0 ? +1 : -1;
            sc = one_sided(ctx, u, j, h, first, v0, d);
            if (sc != DCT_OK && sc != DCT_ERR_TIMEOUT) sc = one_sided(ctx, u, j, h, -first, v0, d);
        }
        st = sc;
        if (st == DCT_OK) {
            out->df[j] = d[0];
            for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) out->dg[i][j] = d[1 + i];
        }
    }
    ctx->phase = saved;
    if (st == DCT_OK) {
        out->f = v0[0];
        for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) out->g[i] = v0[1 + i];
    }
    return st;
}

void dct_search_status_append(dct_search_result *res, const char *fmt, ...)
{
    size_t len = strlen(res->method_status);
    if (len + 3 >= sizeof res->method_status) return;
    if (len > 0) {
        memcpy(res->method_status + len, "; ", 3);
        len += 2;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(res->method_status + len, sizeof res->method_status - len, fmt, ap);
    va_end(ap);
}

/// Context for the stand-alone gradient helpers: no budget, no trial list.
static dct_status helper_ctx(dct_search_ctx *ctx, dct_search_def *def, dct_search_result *res,
                             const dct_search_problem *p, dct_search_cache *cache, const double x[DCT_SEARCH_DIM],
                             double h_norm)
{
    memset(ctx, 0, sizeof *ctx); // freed by the caller whatever happens here
    if (!p || !p->objective || !x || !(h_norm > 0.0 && h_norm <= 0.125)) return DCT_ERR_VALUE;
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) {
        if (!(isfinite(p->lower[i]) && isfinite(p->upper[i]) && p->lower[i] < p->upper[i])) return DCT_ERR_VALUE;
        if (!(x[i] >= p->lower[i] && x[i] <= p->upper[i])) return DCT_ERR_VALUE;
        if (!(p->constraint_scale[i] > 0.0)) return DCT_ERR_VALUE;
    }
    *def = dct_search_def_default();
    def->stop.max_evals = UINT_MAX;
    def->stop.max_wall_s = INFINITY;
    memset(res, 0, sizeof *res);
    dct_status st = dct_search_ctx_init(ctx, p, def, cache, NULL, res);
    ctx->record_trials = false;
    return st;
}

static dct_status gradient_at(dct_search_ctx *ctx, const double x[DCT_SEARCH_DIM], double h,
                              double grad[DCT_SEARCH_DIM])
{
    double u[DCT_SEARCH_DIM];
    dct_search_normalise(ctx->problem, x, u);
    dct_search_fd fd;
    dct_status st = dct_search_fd_gradient(ctx, u, h, &fd);
    if (st != DCT_OK) return st;
    for (int j = 0; j < DCT_SEARCH_DIM; ++j) grad[j] = fd.df[j] / (ctx->problem->upper[j] - ctx->problem->lower[j]);
    return DCT_OK;
}

dct_status dct_search_gradient(const dct_search_problem *problem, dct_search_cache *cache,
                               const double x[DCT_SEARCH_DIM], double h_norm, double grad[DCT_SEARCH_DIM])
{
    dct_search_ctx ctx;
    dct_search_def def;
    dct_search_result res;
    dct_status st = helper_ctx(&ctx, &def, &res, problem, cache, x, h_norm);
    if (st == DCT_OK) st = gradient_at(&ctx, x, h_norm, grad);
    dct_search_ctx_free(&ctx);
    return st;
}

dct_status dct_search_gradient_check(const dct_search_problem *problem, dct_search_cache *cache,
                                     const double x[DCT_SEARCH_DIM], double h_norm, dct_gradient_check *out)
{
    dct_search_ctx ctx;
    dct_search_def def;
    dct_search_result res;
    memset(out, 0, sizeof *out);
    dct_status st = helper_ctx(&ctx, &def, &res, problem, cache, x, h_norm);
    double coarse[DCT_SEARCH_DIM], fine[DCT_SEARCH_DIM];
    if (st == DCT_OK) st = gradient_at(&ctx, x, h_norm, coarse);
    if (st == DCT_OK) st = gradient_at(&ctx, x, 0.5 * h_norm, fine);
    dct_search_ctx_free(&ctx);
    if (st != DCT_OK) return st;
    out->x[0] = x[0];
    out->x[1] = x[1];
    out->h_norm = h_norm;
    double scale = 1e-12;
    for (int j = 0; j < DCT_SEARCH_DIM; ++j) {
        out->central[j] = coarse[j];
        // Central differences have error c2 h^2 + c4 h^4: eliminating h^2 between h
        // and h/2 leaves O(h^4), a reference the h-estimate is measured against.
        out->richardson[j] = (4.0 * fine[j] - coarse[j]) / 3.0;
        if (fabs(out->richardson[j]) > scale) scale = fabs(out->richardson[j]);
    }
    out->max_rel_error = 0.0;
    for (int j = 0; j < DCT_SEARCH_DIM; ++j) {
        out->rel_error[j] = fabs(out->central[j] - out->richardson[j]) / scale;
        if (out->rel_error[j] > out->max_rel_error) out->max_rel_error = out->rel_error[j];
    }
    return DCT_OK;
}
