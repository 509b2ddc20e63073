// SPDX-License-Identifier: MIT
/// "ipopt": minimise smooth_cost subject to g_i / scale_i <= 0 and the bounds, with
/// Ipopt 3.11 (interior point, MUMPS, L-BFGS Hessian).
///
/// Derivatives are central differences of the evaluator in normalised coordinates
/// (dct_search_fd_gradient). The DCT objective has discrete events inside (clutch
/// lock / break-away, a stick-slip count): a forward-sensitivity approach through the
/// event-driven simulation is NOT used, because sensitivities of an event-driven
/// integration jump at every event and say nothing about the count; the evaluator
/// instead supplies smooth_cost (soft count) and Ipopt differentiates that by finite
/// differences at a step (fd_step) well above the integrator's noise. The true cost at
/// Ipopt's solution is reported in result.final.
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

// Ipopt's C header is old-style C; keep our own warnings strict and isolate its.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#pragma GCC diagnostic ignored "-Wpedantic"
#endif
#include <IpStdCInterface.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include "search_impl.h"

static const dct_search_param ipopt_params[] = {
    {"ipopt_grid_start", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(ipopt_grid_start), 0, 1, "",
     "start from the best of a 3x3 grid (else the centre)"},
    {"ipopt_tol", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_tol), 1e-14, 1, "", "Ipopt tol"},
    {"fd_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(fd_step), 1e-9, 0.25, "",
     "central-difference step, normalised"},
};

/// MUMPS (through Ipopt 3.11) keeps global state: one Ipopt solve per process at a time.
static pthread_mutex_t ipopt_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct ipopt_job {
    dct_search_ctx *ctx;
    int iterations;   ///< from the intermediate callback
    bool have_fd;     ///< memo: gradient and Jacobian share one stencil
    double fd_u[DCT_SEARCH_DIM];
    dct_search_fd fd;
    bool fd_failed;
} ipopt_job;

static void copy_u(const Number *x, double u[DCT_SEARCH_DIM])
{
    for (int i = 0; i < DCT_SEARCH_DIM; ++i)
        u[i] = x[i] < 0.0 ? 0.0 : x[i] > 1.0 ? 1.0 : x[i];
}

/// Point value; FALSE tells Ipopt the evaluation failed (it then cuts the step back),
/// which is how a failed simulation or an exhausted budget reaches it.
static Bool point(ipopt_job *job, const Number *x, dct_eval *e)
{
    double u[DCT_SEARCH_DIM];
    copy_u(x, u);
    job->ctx->phase = DCT_SEARCH_PHASE_NLP;
    if (!dct_search_ctx_request_u(job->ctx, u, e))
        return FALSE;
    return e->status == DCT_OK ? TRUE : FALSE;
}

static Bool stencil(ipopt_job *job, const Number *x)
{
    double u[DCT_SEARCH_DIM];
    copy_u(x, u);
    if (job->have_fd && memcmp(u, job->fd_u, sizeof u) == 0)
        return job->fd_failed ? FALSE : TRUE;
    job->have_fd = true;
    memcpy(job->fd_u, u, sizeof u);
    job->fd_failed = dct_search_fd_gradient(job->ctx, u, job->ctx->def->fd_step, &job->fd) != DCT_OK;
    return job->fd_failed ? FALSE : TRUE;
}

static Bool eval_f(Index n, Number *x, Bool new_x, Number *obj, UserDataPtr data)
{
    (void)n;
    (void)new_x;
    dct_eval e;
    if (!point(data, x, &e))
        return FALSE;
    *obj = e.smooth_cost;
    return TRUE;
}

static Bool eval_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr data)
{
    (void)n;
    (void)new_x;
    ipopt_job *job = data;
    dct_eval e;
    if (!point(job, x, &e))
        return FALSE;
    for (Index i = 0; i < m; ++i)
        g[i] = e.g[i] / job->ctx->problem->constraint_scale[i];
    return TRUE;
}

static Bool eval_grad_f(Index n, Number *x, Bool new_x, Number *grad, UserDataPtr data)
{
    (void)new_x;
    ipopt_job *job = data;
    if (!stencil(job, x))
        return FALSE;
    for (Index j = 0; j < n; ++j)
        grad[j] = job->fd.df[j];
    return TRUE;
}

static Bool eval_jac_g(Index n, Number *x, Bool new_x, Index m, Index nele, Index *row, Index *col, Number *values,
                       UserDataPtr data)
{
    (void)new_x;
    (void)nele;
    ipopt_job *job = data;
    if (!values) { // dense 2 x 2 structure
        Index k = 0;
        for (Index i = 0; i < m; ++i)
            for (Index j = 0; j < n; ++j) {
                row[k] = i;
                col[k] = j;
                ++k;
            }
        return TRUE;
    }
    if (!stencil(job, x))
        return FALSE;
    Index k = 0;
    for (Index i = 0; i < m; ++i)
        for (Index j = 0; j < n; ++j)
            values[k++] = job->fd.dg[i][j];
    return TRUE;
}

/// Never called: hessian_approximation = limited-memory.
static Bool eval_h(Index n, Number *x, Bool new_x, Number obj_factor, Index m, Number *lambda, Bool new_lambda,
                   Index nele, Index *row, Index *col, Number *values, UserDataPtr data)
{
    (void)n, (void)x, (void)new_x, (void)obj_factor, (void)m, (void)lambda, (void)new_lambda;
    (void)nele, (void)row, (void)col, (void)values, (void)data;
    return FALSE;
}

static Bool intermediate(Index alg_mod, Index iter, Number obj, Number inf_pr, Number inf_du, Number mu,
                         Number d_norm, Number reg, Number alpha_du, Number alpha_pr, Index ls, UserDataPtr data)
{
    (void)alg_mod, (void)obj, (void)inf_pr, (void)inf_du, (void)mu, (void)d_norm, (void)reg;
    (void)alpha_du, (void)alpha_pr, (void)ls;
    ipopt_job *job = data;
    job->iterations = iter;
    dct_search_ctx *ctx = job->ctx;
    if (ctx->stopped)
        return FALSE;
    return dct_search_now_s() - ctx->t0_s < ctx->def->stop.max_wall_s ? TRUE : FALSE;
}

static const char *ipopt_status_name(enum ApplicationReturnStatus s)
{
    switch (s) {
    case Solve_Succeeded: return "Solve_Succeeded";
    case Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Diverging_Iterates: return "Diverging_Iterates";
    case User_Requested_Stop: return "User_Requested_Stop";
    case Feasible_Point_Found: return "Feasible_Point_Found";
    case Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Restoration_Failed: return "Restoration_Failed";
    case Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Invalid_Option: return "Invalid_Option";
    case Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Unrecoverable_Exception: return "Unrecoverable_Exception";
    case NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Insufficient_Memory: return "Insufficient_Memory";
    case Internal_Error: return "Internal_Error";
    }
    return "unknown Ipopt status";
}

// The setters take char*: copy the literals into writable buffers.
static bool opt_str(IpoptProblem p, const char *key, const char *val)
{
    char k[64], v[64];
    snprintf(k, sizeof k, "%s", key);
    snprintf(v, sizeof v, "%s", val);
    return AddIpoptStrOption(p, k, v) != FALSE;
}

static bool opt_num(IpoptProblem p, const char *key, double val)
{
    char k[64];
    snprintf(k, sizeof k, "%s", key);
    return AddIpoptNumOption(p, k, val) != FALSE;
}

static bool opt_int(IpoptProblem p, const char *key, int val)
{
    char k[64];
    snprintf(k, sizeof k, "%s", key);
    return AddIpoptIntOption(p, k, val) != FALSE;
}

/// Starting point: the best (feasible first, then smooth_cost) of a 3x3 grid at 1/6,
/// 1/2, 5/6 of each range, or the centre.
static void start_point(dct_search_ctx *ctx, double u[DCT_SEARCH_DIM])
{
    u[0] = u[1] = 0.5;
    if (!ctx->def->ipopt_grid_start)
        return;
    static const double f[3] = {1.0 / 6.0, 0.5, 5.0 / 6.0};
    ctx->phase = DCT_SEARCH_PHASE_START;
    bool have = false;
    dct_eval best;
    memset(&best, 0, sizeof best);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double v[DCT_SEARCH_DIM] = {f[i], f[j]};
            dct_eval e;
            if (!dct_search_ctx_request_u(ctx, v, &e))
                return;
            if (!have || dct_search_better_smooth(ctx->problem, &e, &best)) {
                best = e;
                have = true;
                u[0] = v[0];
                u[1] = v[1];
            }
        }
}

static dct_status ipopt_run(dct_search_ctx *ctx, const char *suffix)
{
    (void)suffix;
    const dct_search_def *d = ctx->def;
    dct_search_result *r = ctx->res;
    double u0[DCT_SEARCH_DIM];
    start_point(ctx, u0);
    if (ctx->stopped) {
        dct_search_status_append(r, "Ipopt not started: %s", dct_search_stop_reason_name(r->stop_reason));
        r->final = r->best;
        return DCT_OK;
    }
    Number xl[DCT_SEARCH_DIM] = {0.0, 0.0}, xu[DCT_SEARCH_DIM] = {1.0, 1.0};
    Number gl[DCT_SEARCH_CONSTRAINTS] = {-1e20, -1e20}, gu[DCT_SEARCH_CONSTRAINTS] = {0.0, 0.0};
    Number x[DCT_SEARCH_DIM] = {u0[0], u0[1]};
    Number gv[DCT_SEARCH_CONSTRAINTS], obj = NAN;
    ipopt_job job = {.ctx = ctx};

    pthread_mutex_lock(&ipopt_lock);
    IpoptProblem p = CreateIpoptProblem(DCT_SEARCH_DIM, xl, xu, DCT_SEARCH_CONSTRAINTS, gl, gu,
                                        DCT_SEARCH_DIM * DCT_SEARCH_CONSTRAINTS, 3, 0, eval_f, eval_g, eval_grad_f,
                                        eval_jac_g, eval_h);
    if (!p) {
        pthread_mutex_unlock(&ipopt_lock);
        dct_search_status_append(r, "Ipopt: CreateIpoptProblem failed");
        r->stop_reason = DCT_SEARCH_STOP_ERROR;
        return DCT_ERR_NOMEM;
    }
    double left_s = d->stop.max_wall_s - (dct_search_now_s() - ctx->t0_s);
    bool ok = opt_int(p, "print_level", 0) && opt_str(p, "sb", "yes") &&
              opt_str(p, "hessian_approximation", "limited-memory") && opt_num(p, "tol", d->ipopt_tol) &&
              opt_int(p, "max_iter", (int)(d->stop.max_iter < 1000000000u ? d->stop.max_iter : 1000000000u)) &&
              // CPU time is a backstop; the wall-time limit is enforced by the callbacks.
              opt_num(p, "max_cpu_time", left_s > 1e-3 ? left_s : 1e-3) &&
              // Keep iterates inside the box: the evaluator is only defined there, and a
              // relaxed bound would make the stencil see a clamped, flat function.
              opt_num(p, "bound_relax_factor", 0.0) && opt_str(p, "honor_original_bounds", "yes") &&
              opt_str(p, "mu_strategy", "adaptive");
    ok = ok && SetIntermediateCallback(p, intermediate) != FALSE;
    enum ApplicationReturnStatus s = Invalid_Option;
    ctx->phase = DCT_SEARCH_PHASE_NLP;
    if (ok)
        s = IpoptSolve(p, x, gv, &obj, NULL, NULL, NULL, &job);
    FreeIpoptProblem(p);
    pthread_mutex_unlock(&ipopt_lock);
    if (s == Maximum_CpuTime_Exceeded)
        dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_WALL_TIME);

    dct_search_status_append(r, "Ipopt: %s (%d iterations)", ipopt_status_name(s), job.iterations);
    if (ctx->stopped)
        dct_search_status_append(r, "stopped by %s", dct_search_stop_reason_name(r->stop_reason));
    // The solution's TRUE cost: Ipopt optimised smooth_cost; the answer is judged by cost.
    double u[DCT_SEARCH_DIM];
    copy_u(x, u);
    ctx->phase = DCT_SEARCH_PHASE_NLP;
    dct_eval e;
    if (dct_search_ctx_request_u(ctx, u, &e))
        r->final = e;
    if ((int)s <= (int)Not_Enough_Degrees_Of_Freedom && !ctx->stopped) {
        r->stop_reason = DCT_SEARCH_STOP_ERROR; // set-up or internal failure
        return r->n_evals == 0 ? DCT_ERR_VALUE : DCT_OK;
    }
    return DCT_OK;
}

const dct_search_method dct_search_method_ipopt = {
    .info = {.name = "ipopt",
             .takes_suffix = false,
             .summary = "Ipopt on smooth_cost s.t. g <= 0, central differences, L-BFGS, 3x3 grid start",
             .params = ipopt_params,
             .param_count = sizeof ipopt_params / sizeof ipopt_params[0]},
    .validate = NULL,
    .run = ipopt_run,
};
