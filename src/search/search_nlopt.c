// SPDX-License-Identifier: MIT
/// NLopt methods: "nlopt" (global stage + constrained polish) and "nlopt:<NAME>" (any
/// NLopt algorithm). NLopt works on u in [0,1]^2; the two variables have different
/// scales, and the unit box makes xtol_abs, steps and DIRECT's rectangles isotropic.
///
/// Constraints: algorithms that accept inequality constraints (COBYLA, ISRES,
/// ORIG_DIRECT, MMA, CCSAQ, SLSQP, AUGLAG, AGS) get g_i / scale_i <= 0 as real
/// constraints; for the others nlopt_add_inequality_mconstraint fails with
/// NLOPT_INVALID_ARGS and the objective is penalised by w (v + v^2), v = sum max(0,
/// g_i / scale_i). The best FEASIBLE point is tracked by the evaluation path, not
/// taken from NLopt (COBYLA returns its last point, a penalised run may end outside).
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <nlopt.h>

#include "base/clock.h"
#include "search/search_impl.h"

static const dct_search_param default_params[] = {
    {"global_algorithm", DCT_SEARCH_PARAM_STRING, DCT_SEARCH_OFF(global_algorithm), 0, 0, "", "NLopt global stage"},
    {"global_evals", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(global_evals), 1, 1e9, "",
     "global-stage budget (at most half of max_evals, rounded up)"},
    {"local_algorithm", DCT_SEARCH_PARAM_STRING, DCT_SEARCH_OFF(local_algorithm), 0, 0, "", "NLopt polish stage"},
    {"polish_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(polish_step), 1e-6, 1, "",
     "initial polish step, normalised"},
    {"population", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(population), 0, 1e6, "",
     "stochastic population, 0 = NLopt default"},
    {"penalty_weight", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(penalty_weight), 0, 1e12, "",
     "w in w (v + v^2) for global algorithms without constraints"},
    {"auglag_local", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(auglag_local), 0, 1, "",
     "local algorithms without constraints run inside AUGLAG (else the fixed penalty)"},
    {"fd_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(fd_step), 1e-9, 0.25, "",
     "central-difference step, normalised"},
    {"warm_start", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(warm_start), 0, 1, "",
     "start from the neighbouring entries' optima (calibration batches)"},
    {"warm_max_evals", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(warm_max_evals), 1, 1e9, "",
     "budget of a warm-started run (at most max_evals)"},
    {"warm_global_evals", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(warm_global_evals), 1, 1e9, "",
     "DIRECT-L share of a warm start's global safeguard"},
    {"warm_distinct", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(warm_distinct), 0, 1, "",
     "a safeguard point this far (normalised, inf-norm) from the polished seed is another basin"},
    {"noise_stop", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(noise_stop), 0, 1, "",
     "end the polish after stall_evals requests without a gain above the cost's noise"},
    {"cost_noise_rel", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(cost_noise_rel), 0, 0.1, "",
     "relative cost noise: smaller gains are none"},
    {"stall_evals", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(stall_evals), 1, 1e9, "",
     "requests without a gain that end the polish"},
};

static const dct_search_param named_params[] = {
    {"local_algorithm", DCT_SEARCH_PARAM_STRING, DCT_SEARCH_OFF(local_algorithm), 0, 0, "",
     "subsidiary of AUGLAG / G_MLSL / G_MLSL_LDS"},
    {"initial_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(initial_step), 1e-6, 1, "", "initial step, normalised"},
    {"population", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(population), 0, 1e6, "",
     "stochastic population, 0 = NLopt default"},
    {"penalty_weight", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(penalty_weight), 0, 1e12, "",
     "w in w (v + v^2) for global algorithms without constraints"},
    {"auglag_local", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(auglag_local), 0, 1, "",
     "local algorithms without constraints run inside AUGLAG (else the fixed penalty)"},
    {"fd_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(fd_step), 1e-9, 0.25, "",
     "central-difference step, normalised"},
};

/// Shared by the objective and constraint callbacks of one nlopt_optimize call.
typedef struct nlopt_job {
    dct_search_ctx *ctx;
    nlopt_opt opt;  ///< top-level optimiser, force-stopped when the run stops
    bool penalised; ///< constraints folded into the objective
    bool smooth;    ///< gradient-based: optimise smooth_cost, FD gradients
    double w;       ///< penalty weight
} nlopt_job;

static bool needs_local(nlopt_algorithm a)
{
    return a == NLOPT_AUGLAG || a == NLOPT_AUGLAG_EQ || a == NLOPT_G_MLSL || a == NLOPT_G_MLSL_LDS;
}

static bool uses_gradient(nlopt_algorithm a)
{
    const char *n = nlopt_algorithm_to_string(a);
    return n && (n[0] == 'L' || n[0] == 'G') && n[1] == 'D' && n[2] == '_';
}

static bool is_global(nlopt_algorithm a)
{
    const char *n = nlopt_algorithm_to_string(a);
    return n && n[0] == 'G';
}

static nlopt_algorithm algorithm_of(const char *name)
{
    return name && *name ? nlopt_algorithm_from_string(name) : (nlopt_algorithm)-1;
}

static bool valid_algorithm(nlopt_algorithm a)
{
    return (int)a >= 0 && (int)a < NLOPT_NUM_ALGORITHMS;
}

/// Clamps u into the box; returns the L1 distance it was outside (algorithms without
/// bound support, e.g. NEWUOA, PRAXIS, may step out).
static double clamp_u(const double *u, double uc[DCT_SEARCH_DIM])
{
    double out = 0.0;
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) {
        uc[i] = u[i] < 0.0 ? 0.0 : u[i] > 1.0 ? 1.0 : u[i];
        out += fabs(u[i] - uc[i]);
    }
    return out;
}

static double objective(unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    nlopt_job *job = data;
    dct_search_ctx *ctx = job->ctx;
    double uc[DCT_SEARCH_DIM];
    double outside = clamp_u(u, uc);
    dct_eval e;
    if (!dct_search_ctx_request_u(ctx, uc, &e)) {
        nlopt_force_stop(job->opt); // budget, wall time or stage share used
        if (grad) grad[0] = grad[1] = 0.0;
        return ctx->problem->failure_cost;
    }
    double v = dct_search_violation(ctx->problem, &e);
    double value = job->smooth ? e.smooth_cost : e.cost;
    if (job->penalised) value += job->w * (v + v * v);
    if (outside > 0.0) value += ctx->problem->failure_cost * outside; // beyond the box: worse than a failure per unit

    if (grad) {
        dct_search_fd fd;
        dct_status st = e.status == DCT_OK ? dct_search_fd_gradient(ctx, uc, ctx->def->fd_step, &fd) : e.status;
        if (st == DCT_ERR_TIMEOUT) nlopt_force_stop(job->opt);
        for (int j = 0; j < DCT_SEARCH_DIM; ++j) {
            if (st != DCT_OK) {
                grad[j] = 0.0; // failed stencil: no slope information at this point
                continue;
            }
            grad[j] = fd.df[j];
            if (job->penalised) {
                for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i)
                    if (fd.g[i] > 0.0) grad[j] += job->w * (1.0 + 2.0 * v) * fd.dg[i][j];
            }
        }
    }
    return value;
}

static void constraints(unsigned m, double *result, unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    nlopt_job *job = data;
    dct_search_ctx *ctx = job->ctx;
    double uc[DCT_SEARCH_DIM];
    clamp_u(u, uc);
    dct_eval e;
    if (!dct_search_ctx_request_u(ctx, uc, &e)) {
        nlopt_force_stop(job->opt);
        for (unsigned i = 0; i < m; ++i) result[i] = 1.0;
        if (grad) memset(grad, 0, sizeof(double) * m * DCT_SEARCH_DIM);
        return;
    }
    for (unsigned i = 0; i < m; ++i) result[i] = e.g[i] / ctx->problem->constraint_scale[i];
    if (grad) {
        dct_search_fd fd;
        dct_status st = e.status == DCT_OK ? dct_search_fd_gradient(ctx, uc, ctx->def->fd_step, &fd) : e.status;
        if (st == DCT_ERR_TIMEOUT) nlopt_force_stop(job->opt);
        for (unsigned i = 0; i < m; ++i)
            for (int j = 0; j < DCT_SEARCH_DIM; ++j)
                grad[i * DCT_SEARCH_DIM + (unsigned)j] = st == DCT_OK ? fd.dg[i][j] : 0.0;
    }
}

static void set_stops(nlopt_opt o, const dct_search_stop *s)
{
    nlopt_set_xtol_abs1(o, s->xtol_abs);
    nlopt_set_ftol_rel(o, s->ftol_rel);
    nlopt_set_ftol_abs(o, s->ftol_abs);
}

/// An NLopt run of alg (local: the subsidiary of AUGLAG and MLSL) as every stage and the
/// set-up check make it: the two limits as inequality constraints, or AUGLAG around a local
/// method without constraint support, or (*penalised) the fixed exact penalty; bounds, the
/// objective, the stops, the population, the initial step and the subsidiary. Constraint
/// support is NLopt's own answer: adding them fails with INVALID_ARGS. Returns NLopt's answer to
/// the set-up (NLOPT_OUT_OF_MEMORY, with nothing made, when an optimiser cannot be created).
static nlopt_result set_up(const dct_search_def *d, nlopt_algorithm alg, nlopt_algorithm local, double step,
                           nlopt_func f, nlopt_mfunc c, void *data, nlopt_opt *opt_out, nlopt_opt *lopt_out,
                           nlopt_algorithm *top_out, nlopt_algorithm *sub_out, bool *penalised)
{
    const double lb[DCT_SEARCH_DIM] = {0.0, 0.0}, ub[DCT_SEARCH_DIM] = {1.0, 1.0};
    const double tol[DCT_SEARCH_CONSTRAINTS] = {0.0, 0.0};
    *opt_out = *lopt_out = NULL;
    *penalised = false;
    nlopt_algorithm top = alg, sub = needs_local(alg) ? local : (nlopt_algorithm)-1;
    nlopt_opt opt = nlopt_create(top, DCT_SEARCH_DIM);
    if (!opt) return NLOPT_OUT_OF_MEMORY;
    nlopt_result ret = nlopt_add_inequality_mconstraint(opt, DCT_SEARCH_CONSTRAINTS, c, data, tol);
    if (ret == NLOPT_INVALID_ARGS && !is_global(alg) && d->auglag_local) {
        // A local method without constraints (BOBYQA, SBPLX, NEWUOA, ...): its penalised
        // objective is NLopt's augmented Lagrangian, smooth at the limit, with the
        // method as the subsidiary solver. A fixed exact penalty puts a kink on the
        // limit, on which a model-based method stalls (docs/search.md).
        nlopt_destroy(opt);
        top = NLOPT_AUGLAG;
        sub = alg;
        opt = nlopt_create(top, DCT_SEARCH_DIM);
        if (!opt) return NLOPT_OUT_OF_MEMORY;
        ret = nlopt_add_inequality_mconstraint(opt, DCT_SEARCH_CONSTRAINTS, c, data, tol);
    }
    if (ret == NLOPT_INVALID_ARGS) {
        *penalised = true; // no constraint support: fixed exact penalty w (v + v^2)
        ret = NLOPT_SUCCESS;
    }
    if (ret > 0) ret = nlopt_set_lower_bounds(opt, lb);
    if (ret > 0) ret = nlopt_set_upper_bounds(opt, ub);
    if (ret > 0) ret = nlopt_set_min_objective(opt, f, data);
    set_stops(opt, &d->stop);
    if (ret > 0 && d->population > 0) ret = nlopt_set_population(opt, d->population);
    if (ret > 0) ret = nlopt_set_initial_step1(opt, step);
    nlopt_opt lopt = NULL;
    if (ret > 0 && valid_algorithm(sub)) {
        lopt = nlopt_create(sub, DCT_SEARCH_DIM);
        if (!lopt) {
            nlopt_destroy(opt);
            return NLOPT_OUT_OF_MEMORY;
        }
        set_stops(lopt, &d->stop);
        nlopt_set_initial_step1(lopt, step);
        if (d->population > 0) nlopt_set_population(lopt, d->population);
        ret = nlopt_set_local_optimizer(opt, lopt);
    }
    *opt_out = opt;
    *lopt_out = lopt;
    *top_out = top;
    *sub_out = sub;
    return ret;
}

/// One nlopt_optimize call from u (in/out). eval_share = 0: the rest of the run's
/// budget, else at most that many requests (evaluations or cache hits) in this stage. Appends
/// "<NAME>: <result>" to the status text. Returns DCT_OK, DCT_ERR_VALUE (NLopt refused
/// the set-up) or DCT_ERR_NOMEM.
static dct_status run_stage(dct_search_ctx *ctx, nlopt_algorithm alg, nlopt_algorithm local, double step,
                            unsigned eval_share, dct_search_phase phase, double u[DCT_SEARCH_DIM])
{
    const dct_search_def *d = ctx->def;
    dct_search_result *r = ctx->res;
    nlopt_job job = {.ctx = ctx, .penalised = false, .w = d->penalty_weight};
    nlopt_opt opt = NULL, lopt = NULL;
    nlopt_algorithm top = alg, sub = (nlopt_algorithm)-1;
    nlopt_result ret =
        set_up(d, alg, local, step, objective, constraints, &job, &opt, &lopt, &top, &sub, &job.penalised);
    if (ret == NLOPT_OUT_OF_MEMORY) return DCT_ERR_NOMEM;
    job.opt = opt;
    job.smooth = uses_gradient(alg) || (valid_algorithm(sub) && uses_gradient(sub));
    // Request cap: bounds loops on cache hits; the real-evaluation budget is ours.
    unsigned remaining = ctx->max_evals > r->n_evals ? ctx->max_evals - (unsigned)r->n_evals : 0;
    unsigned share = eval_share > 0 && eval_share < remaining ? eval_share : remaining;
    if (ret > 0) ret = nlopt_set_maxeval(opt, (int)(share < 100000000u ? 20u * share + 200u : 2000000000u));
    double left_s = d->stop.max_wall_s - (dct_monotonic_s() - ctx->t0_s);
    if (ret > 0) ret = nlopt_set_maxtime(opt, left_s > 1e-3 ? left_s : 1e-3);
    char label[2 * DCT_SEARCH_NAME_MAX + 16];
    if (top == NLOPT_AUGLAG && sub == alg)
        snprintf(label, sizeof label, "%s (in AUGLAG)", nlopt_algorithm_to_string(alg));
    else if (valid_algorithm(sub))
        snprintf(label, sizeof label, "%s (local %s)%s", nlopt_algorithm_to_string(alg), nlopt_algorithm_to_string(sub),
                 job.penalised ? " (penalised)" : "");
    else
        snprintf(label, sizeof label, "%s%s", nlopt_algorithm_to_string(alg), job.penalised ? " (penalised)" : "");
    if (ret <= 0) {
        const char *em = nlopt_get_errmsg(opt);
        dct_search_status_append(r, "%s: set-up refused: %s (%s)", label, nlopt_result_to_string(ret), em ? em : "");
        nlopt_destroy(lopt);
        nlopt_destroy(opt);
        return DCT_ERR_VALUE;
    }
    ctx->stage_limit = eval_share > 0 ? r->n_evals + r->n_cache_hits + eval_share : 0;
    ctx->stage_stopped = false;
    ctx->phase = phase;
    size_t evals_before = r->n_evals;
    // Fixed seed before every run: NLopt's default seed is the time of day.
    nlopt_srand(d->seed);
    double minf = HUGE_VAL;
    ret = nlopt_optimize(opt, u, &minf);
    ctx->stage_limit = 0;
    if (ret == NLOPT_MAXTIME_REACHED)
        dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_WALL_TIME); // NLopt saw the same limit first
    const char *why = "";
    if (ret == NLOPT_FORCED_STOP)
        why = ctx->stopped ? (r->stop_reason == DCT_SEARCH_STOP_BUDGET ? " (evaluation budget)" : " (wall time)")
              : ctx->stage_stopped ? " (stage budget)"
                                   : "";
    dct_search_status_append(r, "%s: %s%s, %zu evaluations", label, nlopt_result_to_string(ret), why,
                             r->n_evals - evals_before);
    dct_status st = DCT_OK;
    if (ret == NLOPT_INVALID_ARGS) {
        const char *em = nlopt_get_errmsg(opt);
        if (em) dct_search_status_append(r, "%s", em);
        st = DCT_ERR_VALUE; // whatever it evaluated first, the method did not run: no optimum
        r->stop_reason = DCT_SEARCH_STOP_ERROR;
    } else if (ret == NLOPT_OUT_OF_MEMORY) {
        st = DCT_ERR_NOMEM;
    } else if (ret == NLOPT_FAILURE && !ctx->stopped) {
        r->stop_reason = DCT_SEARCH_STOP_ERROR;
    }
    nlopt_destroy(lopt);
    nlopt_destroy(opt);
    return st;
}

/// The method's own answer: its returned u, evaluated (normally a cache hit).
static void set_final(dct_search_ctx *ctx, const double u[DCT_SEARCH_DIM])
{
    double uc[DCT_SEARCH_DIM];
    clamp_u(u, uc);
    dct_eval e;
    if (dct_search_ctx_request_u(ctx, uc, &e)) ctx->res->final = e;
}

static double probe_objective(unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    (void)data;
    if (grad) {
        grad[0] = 2.0 * (u[0] - 0.3);
        grad[1] = 2.0 * (u[1] - 0.6);
    }
    return (u[0] - 0.3) * (u[0] - 0.3) + (u[1] - 0.6) * (u[1] - 0.6);
}

static void probe_constraints(unsigned m, double *result, unsigned n, const double *u, double *grad, void *data)
{
    (void)n;
    (void)data;
    for (unsigned i = 0; i < m; ++i) {
        result[i] = u[i % DCT_SEARCH_DIM] - 2.0; // never active inside the box
        if (grad)
            for (int j = 0; j < DCT_SEARCH_DIM; ++j) grad[i * DCT_SEARCH_DIM + (unsigned)j] = j == (int)(i % 2) ? 1 : 0;
    }
}

/// Whether the linked NLopt runs algorithm a with local l set up as run_stage sets them up
/// (the two limits as constraints, or AUGLAG around a local method without constraint support,
/// the subsidiary, the population): a few steps on a 2-D quadratic. NLopt answers
/// NLOPT_INVALID_ARGS for what it cannot run: an algorithm its build lacks (Debian's libnlopt0 is
/// the C-only build: no StoGO, AGS, LD_LBFGS_NOCEDAL), AUGLAG_EQ over a subsidiary without
/// inequality constraints, a population too small. Its reason goes to why.
static bool algorithm_runs(const dct_search_def *d, nlopt_algorithm a, nlopt_algorithm l, char *why, size_t why_size)
{
    nlopt_opt o = NULL, lo = NULL;
    nlopt_algorithm top, sub;
    bool penalised;
    nlopt_result r =
        set_up(d, a, l, d->initial_step, probe_objective, probe_constraints, NULL, &o, &lo, &top, &sub, &penalised);
    if (r == NLOPT_OUT_OF_MEMORY) {
        snprintf(why, why_size, "NLopt cannot create it");
        return false;
    }
    if (r > 0) nlopt_set_maxeval(o, 20);
    double u[DCT_SEARCH_DIM] = {0.5, 0.5}, f = 0.0;
    nlopt_srand(1);
    if (r > 0) r = nlopt_optimize(o, u, &f);
    const char *em = nlopt_get_errmsg(o);
    snprintf(why, why_size, "%s", em && *em ? em : nlopt_result_to_string(r));
    nlopt_destroy(lo);
    nlopt_destroy(o);
    return r != NLOPT_INVALID_ARGS;
}

/// "2.7.1": the linked library's version, for messages.
static const char *nlopt_version_text(void)
{
    static char text[32];
    int major = 0, minor = 0, bugfix = 0;
    nlopt_version(&major, &minor, &bugfix);
    snprintf(text, sizeof text, "%d.%d.%d", major, minor, bugfix);
    return text;
}

bool dct_search_nlopt_name_ok(const char *name)
{
    return valid_algorithm(algorithm_of(name));
}

/// A set-up the linked NLopt does not run, refused before any evaluation: `what` says which
/// settings make it (e.g. "global_algorithm = AUGLAG with local_algorithm = LN_BOBYQA").
static dct_status validate_runs(const dct_search_def *d, nlopt_algorithm a, nlopt_algorithm l, const char *what,
                                char *msg, size_t msg_size)
{
    char why[256];
    if (algorithm_runs(d, a, l, why, sizeof why)) return DCT_OK;
    if (msg && msg_size)
        snprintf(msg, msg_size,
                 "%s: the linked NLopt %s does not run it (%s; a build without that algorithm, a "
                 "subsidiary without inequality constraints under AUGLAG_EQ, or a population too small; "
                 "docs/search.md)",
                 what, nlopt_version_text(), why);
    return DCT_ERR_REFERENCE;
}

/// The local algorithm runs on its own as the polish (and as a subsidiary): a local one.
static dct_status validate_local(const char *name, char *msg, size_t msg_size)
{
    nlopt_algorithm l = algorithm_of(name);
    if (valid_algorithm(l) && (is_global(l) || needs_local(l))) {
        if (msg && msg_size)
            snprintf(msg, msg_size,
                     "search parameter \"local_algorithm\" = \"%s\": expected a local NLopt algorithm (LN_* or "
                     "LD_*, e.g. LN_COBYLA, LN_BOBYQA), not a global one or one that needs a subsidiary itself",
                     name);
        return DCT_ERR_REFERENCE;
    }
    return DCT_OK;
}

static dct_status default_validate(const char *suffix, const dct_search_def *def, const dct_search_problem *p,
                                   char *msg, size_t msg_size)
{
    (void)suffix;
    (void)p;
    // The names themselves were checked for every method (dct_search_def_validate).
    dct_status st = validate_local(def->local_algorithm, msg, msg_size);
    nlopt_algorithm g = algorithm_of(def->global_algorithm), l = algorithm_of(def->local_algorithm);
    char what[2 * DCT_SEARCH_NAME_MAX + 64];
    snprintf(what, sizeof what, "global_algorithm = %s with local_algorithm = %s", def->global_algorithm,
             def->local_algorithm);
    if (st == DCT_OK) st = validate_runs(def, g, l, what, msg, msg_size); // the global stage
    snprintf(what, sizeof what, "local_algorithm = %s (the polish)", def->local_algorithm);
    if (st == DCT_OK) st = validate_runs(def, l, l, what, msg, msg_size); // the polish
    return st;
}

/// Warm start: each seed (a neighbouring entry's optimum) is simulated here first.
static void warm_seeds(dct_search_ctx *ctx)
{
    const dct_search_problem *p = ctx->problem;
    ctx->phase = DCT_SEARCH_PHASE_START;
    for (size_t i = 0; i < p->seed_count; ++i) {
        double u[DCT_SEARCH_DIM], uc[DCT_SEARCH_DIM];
        dct_search_normalise(p, p->seeds[i].x, u);
        clamp_u(u, uc); // another torque level's reserve may put a seed outside this box
        dct_eval e;
        if (!dct_search_ctx_request_u(ctx, uc, &e)) break;
    }
}

/// A polish (the local algorithm from u, noise-tied stop when on) with at most `share` requests
/// (0 = the rest of the budget).
static dct_status polish(dct_search_ctx *ctx, unsigned share, double u[DCT_SEARCH_DIM])
{
    const dct_search_def *d = ctx->def;
    nlopt_algorithm l = algorithm_of(d->local_algorithm);
    double uc[DCT_SEARCH_DIM];
    clamp_u(u, uc);
    dct_search_stall_start(ctx, d->noise_stop ? d->stall_evals : 0);
    dct_status st = run_stage(ctx, l, l, d->polish_step, share, DCT_SEARCH_PHASE_LOCAL, uc);
    dct_search_stall_start(ctx, 0);
    if (ctx->stall_hit) dct_search_status_append(ctx->res, "noise stop: no gain above %g relative", d->cost_noise_rel);
    ctx->stall_hit = false;
    u[0] = uc[0];
    u[1] = uc[1];
    return st;
}

static unsigned requests_left(const dct_search_ctx *ctx)
{
    size_t used = ctx->res->n_evals + ctx->res->n_resumed;
    return ctx->max_evals > used ? ctx->max_evals - (unsigned)used : 0;
}

/// Warm start: the seeds, a polish from the best of them, then a short DIRECT-L safeguard
/// over the whole box; when the safeguard finds a better point elsewhere (a gain beyond the
/// cost's noise, farther than warm_distinct), a second polish from it, with the cold budget. Another basin is found
/// when it is wider than DIRECT's first divisions (thirds of the box).
static dct_status warm_run(dct_search_ctx *ctx)
{
    const dct_search_def *d = ctx->def;
    dct_search_result *r = ctx->res;
    nlopt_algorithm g = algorithm_of(d->global_algorithm), l = algorithm_of(d->local_algorithm);
    if (d->warm_max_evals < ctx->max_evals) ctx->max_evals = d->warm_max_evals;
    dct_search_status_append(r, "warm start from %zu seeds", ctx->problem->seed_count);
    unsigned safeguard = d->warm_global_evals;
    warm_seeds(ctx);
    double u[DCT_SEARCH_DIM] = {0.5, 0.5};
    if (ctx->stopped || !r->found) {
        set_final(ctx, u);
        return DCT_OK;
    }
    dct_search_normalise(ctx->problem, r->best.x, u);
    unsigned left = requests_left(ctx);
    dct_status st = polish(ctx, left > safeguard + 1 ? left - safeguard : 1, u);
    if (st != DCT_OK || ctx->stopped) {
        set_final(ctx, u);
        return st;
    }
    dct_eval local = r->best;
    double ug[DCT_SEARCH_DIM] = {0.5, 0.5};
    st = run_stage(ctx, g, l, d->initial_step, safeguard, DCT_SEARCH_PHASE_GLOBAL, ug);
    if (st != DCT_OK || ctx->stopped) {
        set_final(ctx, u);
        return st;
    }
    double ub[DCT_SEARCH_DIM], ul[DCT_SEARCH_DIM];
    dct_search_normalise(ctx->problem, r->best.x, ub);
    dct_search_normalise(ctx->problem, local.x, ul);
    bool elsewhere = fabs(ub[0] - ul[0]) > d->warm_distinct || fabs(ub[1] - ul[1]) > d->warm_distinct;
    bool gain = dct_search_better(ctx->problem, &r->best, &local) &&
                (!local.feasible || local.cost - r->best.cost > d->cost_noise_rel * fabs(local.cost));
    if (elsewhere && gain) {
        // Another basin: the seeds were misleading, so this polish has the cold run's budget.
        ctx->max_evals = d->stop.max_evals;
        ub[0] = fmin(fmax(ub[0], 0.0), 1.0);
        ub[1] = fmin(fmax(ub[1], 0.0), 1.0);
        st = polish(ctx, 0, ub);
        set_final(ctx, ub);
        return st;
    }
    set_final(ctx, u);
    return st;
}

static dct_status default_run(dct_search_ctx *ctx, const char *suffix)
{
    (void)suffix;
    const dct_search_def *d = ctx->def;
    dct_search_result *r = ctx->res;
    if (d->warm_start && ctx->problem->seed_count > 0) return warm_run(ctx);
    nlopt_algorithm g = algorithm_of(d->global_algorithm), l = algorithm_of(d->local_algorithm);
    // Global stage: its share is capped at half of the budget so the polish always runs.
    unsigned half = ctx->max_evals - ctx->max_evals / 2;
    unsigned share = d->global_evals < half ? d->global_evals : half;
    if (share < d->global_evals) // said, not silent: the status goes to result.json and the tables
        dct_search_status_append(r, "global stage capped at %u of global_evals %u (half of max_evals %u)", share,
                                 d->global_evals, ctx->max_evals);
    double u[DCT_SEARCH_DIM] = {0.5, 0.5};
    dct_status st = run_stage(ctx, g, l, d->initial_step, share, DCT_SEARCH_PHASE_GLOBAL, u);
    if (st != DCT_OK || ctx->stopped) {
        set_final(ctx, u);
        return st;
    }
    // Polish from the best point so far (best feasible, else least violation).
    if (r->found) dct_search_normalise(ctx->problem, r->best.x, u);
    st = polish(ctx, 0, u);
    set_final(ctx, u);
    return st;
}

static dct_status named_validate(const char *suffix, const dct_search_def *def, const dct_search_problem *p, char *msg,
                                 size_t msg_size)
{
    (void)p;
    nlopt_algorithm a = algorithm_of(suffix);
    if (!valid_algorithm(a)) {
        if (msg && msg_size)
            snprintf(msg, msg_size,
                     "search method \"%s\": \"%s\" is not an NLopt algorithm name (expected nlopt:<NAME> with NAME as "
                     "nlopt_algorithm_from_string spells it, e.g. nlopt:GN_DIRECT_L)",
                     def->method, suffix);
        return DCT_ERR_REFERENCE;
    }
    if (needs_local(a)) {
        dct_status st = validate_local(def->local_algorithm, msg, msg_size);
        if (st != DCT_OK) return st;
    }
    char what[2 * DCT_SEARCH_NAME_MAX + 64];
    if (needs_local(a))
        snprintf(what, sizeof what, "method %s with local_algorithm = %s", def->method, def->local_algorithm);
    else
        snprintf(what, sizeof what, "method %s", def->method);
    return validate_runs(def, a, algorithm_of(def->local_algorithm), what, msg, msg_size);
}

static dct_status named_run(dct_search_ctx *ctx, const char *suffix)
{
    nlopt_algorithm a = algorithm_of(suffix);
    double u[DCT_SEARCH_DIM] = {0.5, 0.5};
    dct_status st = run_stage(ctx, a, algorithm_of(ctx->def->local_algorithm), ctx->def->initial_step, 0,
                              is_global(a) ? DCT_SEARCH_PHASE_GLOBAL : DCT_SEARCH_PHASE_LOCAL, u);
    set_final(ctx, u);
    return st;
}

const dct_search_method dct_search_method_nlopt_default = {
    .info = {.name = "nlopt",
             .takes_suffix = false,
             .summary = "GN_DIRECT_L global stage (global_evals), then LN_COBYLA polish with the two limits",
             .params = default_params,
             .param_count = sizeof default_params / sizeof default_params[0]},
    .validate = default_validate,
    .run = default_run,
};

const dct_search_method dct_search_method_nlopt_named = {
    .info = {.name = "nlopt:",
             .takes_suffix = true,
             .summary = "any NLopt algorithm by name (nlopt:GN_CRS2_LM, nlopt:LN_BOBYQA, ...), from the box centre",
             .params = named_params,
             .param_count = sizeof named_params / sizeof named_params[0]},
    .validate = named_validate,
    .run = named_run,
};
