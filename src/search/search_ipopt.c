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

#include "base/clock.h"
#include "search/search_impl.h"

static const dct_search_param ipopt_params[] = {
    {"ipopt_grid_start", DCT_SEARCH_PARAM_BOOL, DCT_SEARCH_OFF(ipopt_grid_start), 0, 1, "",
     "start from the best of a 3x3 grid (else the centre)"},
    {"ipopt_tol", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_tol), 1e-14, 1, "", "Ipopt tol"},
    {"ipopt_start_margin", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_start_margin), 0.01, 0.49, "",
     "start grid at margin, 1/2, 1 - margin of each range"},
    {"ipopt_mu_init", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_mu_init), 1e-9, 1, "",
     "Ipopt mu_init (monotone barrier)"},
    {"ipopt_first_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_first_step), 1e-3, 1, "",
     "longest first quasi-Newton step, normalised (sets limited_memory_init_val)"},
    {"ipopt_starts", DCT_SEARCH_PARAM_UINT, DCT_SEARCH_OFF(ipopt_starts), 1, 4, "",
     "Ipopt solves from the best grid points (multi-start)"},
    {"ipopt_acceptable_tol", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(ipopt_acceptable_tol), 1e-14, 1, "",
     "Ipopt acceptable_tol (with 2 settled iterations)"},
    {"fd_step", DCT_SEARCH_PARAM_DOUBLE, DCT_SEARCH_OFF(fd_step), 1e-9, 0.25, "",
     "central-difference step, normalised"},
};

/// MUMPS (through Ipopt 3.11) keeps global state: one Ipopt solve per process at a time.
static pthread_mutex_t ipopt_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct ipopt_job {
    dct_search_ctx *ctx;
    int iterations; ///< from the intermediate callback
    bool have_fd;   ///< memo: gradient and Jacobian share one stencil
    double fd_u[DCT_SEARCH_DIM];
    dct_search_fd fd;
    bool fd_failed;
} ipopt_job;

static void copy_u(const Number *x, double u[DCT_SEARCH_DIM])
{
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) u[i] = x[i] < 0.0 ? 0.0 : x[i] > 1.0 ? 1.0 : x[i];
}

/// Point value; FALSE tells Ipopt the evaluation failed (it then cuts the step back),
/// which is how a failed simulation or an exhausted budget reaches it.
static Bool point(ipopt_job *job, const Number *x, dct_eval *e)
{
    double u[DCT_SEARCH_DIM];
    copy_u(x, u);
    job->ctx->phase = DCT_SEARCH_PHASE_NLP;
    if (!dct_search_ctx_request_u(job->ctx, u, e)) return FALSE;
    return e->status == DCT_OK ? TRUE : FALSE;
}

static Bool stencil(ipopt_job *job, const Number *x)
{
    double u[DCT_SEARCH_DIM];
    copy_u(x, u);
    if (job->have_fd && memcmp(u, job->fd_u, sizeof u) == 0) return job->fd_failed ? FALSE : TRUE;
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
    if (!point(data, x, &e)) return FALSE;
    *obj = e.smooth_cost;
    return TRUE;
}

static Bool eval_g(Index n, Number *x, Bool new_x, Index m, Number *g, UserDataPtr data)
{
    (void)n;
    (void)new_x;
    ipopt_job *job = data;
    dct_eval e;
    if (!point(job, x, &e)) return FALSE;
    for (Index i = 0; i < m; ++i) g[i] = e.g[i] / job->ctx->problem->constraint_scale[i];
    return TRUE;
}

static Bool eval_grad_f(Index n, Number *x, Bool new_x, Number *grad, UserDataPtr data)
{
    (void)new_x;
    ipopt_job *job = data;
    if (!stencil(job, x)) return FALSE;
    for (Index j = 0; j < n; ++j) grad[j] = job->fd.df[j];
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
    if (!stencil(job, x)) return FALSE;
    Index k = 0;
    for (Index i = 0; i < m; ++i)
        for (Index j = 0; j < n; ++j) values[k++] = job->fd.dg[i][j];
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

static Bool intermediate(Index alg_mod, Index iter, Number obj, Number inf_pr, Number inf_du, Number mu, Number d_norm,
                         Number reg, Number alpha_du, Number alpha_pr, Index ls, UserDataPtr data)
{
    (void)alg_mod, (void)obj, (void)inf_pr, (void)inf_du, (void)mu, (void)d_norm, (void)reg;
    (void)alpha_du, (void)alpha_pr, (void)ls;
    ipopt_job *job = data;
    job->iterations = iter;
    dct_search_ctx *ctx = job->ctx;
    if (ctx->stopped) return FALSE;
    if (dct_monotonic_s() - ctx->t0_s >= ctx->def->stop.max_wall_s) {
        dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_WALL_TIME); // and no further start
        return FALSE;
    }
    return TRUE;
}

/// Statuses that say the problem or Ipopt itself is broken: another start would fail the
/// same way. (Invalid_Number_Detected is not one: it is what a failed gradient stencil
/// gives, and another start may not meet that point.)
static bool setup_failure(enum ApplicationReturnStatus s)
{
    return s == Invalid_Option || s == Invalid_Problem_Definition || s == Not_Enough_Degrees_Of_Freedom ||
           s == Insufficient_Memory || s == Unrecoverable_Exception || s == NonIpopt_Exception_Thrown ||
           s == Internal_Error;
}

static const char *ipopt_status_name(enum ApplicationReturnStatus s)
{
    switch (s) {
    case Solve_Succeeded:
        return "Solve_Succeeded";
    case Solved_To_Acceptable_Level:
        return "Solved_To_Acceptable_Level";
    case Infeasible_Problem_Detected:
        return "Infeasible_Problem_Detected";
    case Search_Direction_Becomes_Too_Small:
        return "Search_Direction_Becomes_Too_Small";
    case Diverging_Iterates:
        return "Diverging_Iterates";
    case User_Requested_Stop:
        return "User_Requested_Stop";
    case Feasible_Point_Found:
        return "Feasible_Point_Found";
    case Maximum_Iterations_Exceeded:
        return "Maximum_Iterations_Exceeded";
    case Restoration_Failed:
        return "Restoration_Failed";
    case Error_In_Step_Computation:
        return "Error_In_Step_Computation";
    case Maximum_CpuTime_Exceeded:
        return "Maximum_CpuTime_Exceeded";
    case Not_Enough_Degrees_Of_Freedom:
        return "Not_Enough_Degrees_Of_Freedom";
    case Invalid_Problem_Definition:
        return "Invalid_Problem_Definition";
    case Invalid_Option:
        return "Invalid_Option";
    case Invalid_Number_Detected:
        return "Invalid_Number_Detected";
    case Unrecoverable_Exception:
        return "Unrecoverable_Exception";
    case NonIpopt_Exception_Thrown:
        return "NonIpopt_Exception_Thrown";
    case Insufficient_Memory:
        return "Insufficient_Memory";
    case Internal_Error:
        return "Internal_Error";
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

/// Starting points: the 3x3 grid at margin, 1/2, 1 - margin of each range, best first
/// (feasible first, then smooth_cost); or the centre alone. A small margin puts starts
/// near the bounds, where calibration optima often sit (a pressure limit) and which an
/// interior-point method otherwise approaches only slowly. Returns how many were filled.
static int start_points(dct_search_ctx *ctx, double u[9][DCT_SEARCH_DIM])
{
    if (!ctx->def->ipopt_grid_start) {
        u[0][0] = u[0][1] = 0.5;
        return 1;
    }
    const double m = ctx->def->ipopt_start_margin;
    const double f[3] = {m, 0.5, 1.0 - m};
    ctx->phase = DCT_SEARCH_PHASE_START;
    dct_eval e[9];
    int n = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double v[DCT_SEARCH_DIM] = {f[i], f[j]};
            if (!dct_search_ctx_request_u(ctx, v, &e[n])) return n; // stopped: the points evaluated so far, ranked
            // Insertion by rank keeps the grid order among equals (deterministic).
            int k = n;
            while (k > 0 && dct_search_better_smooth(ctx->problem, &e[n], &e[k - 1])) --k;
            dct_eval tmp = e[n];
            memmove(&e[k + 1], &e[k], (size_t)(n - k) * sizeof e[0]);
            memmove(&u[k + 1], &u[k], (size_t)(n - k) * sizeof u[0]);
            e[k] = tmp;
            u[k][0] = v[0];
            u[k][1] = v[1];
            ++n;
        }
    return n;
}

typedef enum start_outcome {
    START_SOLVED,         ///< Ipopt ran; its status says how it ended
    START_STOPPED,        ///< the run stopped (budget, wall time) before Ipopt started
    START_STENCIL_FAILED, ///< a simulation of the start's stencil failed: skip this start
    START_NOMEM,          ///< CreateIpoptProblem failed
} start_outcome;

/// One Ipopt solve from u0, ending when Ipopt converges (to the acceptable level: the
/// surrogate is only smooth to ~1e-4) or the run stops. u0 is overwritten with the
/// solution; *status is Ipopt's when START_SOLVED.
static start_outcome solve_from(ipopt_job *job, double u0[DCT_SEARCH_DIM], enum ApplicationReturnStatus *status)
{
    dct_search_ctx *ctx = job->ctx;
    const dct_search_def *d = ctx->def;
    Number xl[DCT_SEARCH_DIM] = {0.0, 0.0}, xu[DCT_SEARCH_DIM] = {1.0, 1.0};
    Number gl[DCT_SEARCH_CONSTRAINTS] = {-1e20, -1e20}, gu[DCT_SEARCH_CONSTRAINTS] = {0.0, 0.0};
    Number x[DCT_SEARCH_DIM] = {u0[0], u0[1]};
    Number gv[DCT_SEARCH_CONSTRAINTS], obj = NAN;
    // L-BFGS starts from B0 = b I, so the first step is -grad / b. Ipopt's b = 1 sends a
    // gradient of a few units per range far across the box, past the basin the start
    // point was chosen for; b = |grad|_inf / first_step bounds that step instead. The
    // stencil is the one Ipopt asks for next (memo), so this costs no simulation.
    ctx->phase = DCT_SEARCH_PHASE_NLP;
    if (!stencil(job, x)) {
        return ctx->stopped ? START_STOPPED : START_STENCIL_FAILED;
    }
    double gmax = fmax(fabs(job->fd.df[0]), fabs(job->fd.df[1]));
    double b0 = fmax(1.0, gmax / d->ipopt_first_step);

    pthread_mutex_lock(&ipopt_lock);
    IpoptProblem p = CreateIpoptProblem(DCT_SEARCH_DIM, xl, xu, DCT_SEARCH_CONSTRAINTS, gl, gu,
                                        DCT_SEARCH_DIM * DCT_SEARCH_CONSTRAINTS, 3, 0, eval_f, eval_g, eval_grad_f,
                                        eval_jac_g, eval_h);
    if (!p) {
        pthread_mutex_unlock(&ipopt_lock);
        return START_NOMEM;
    }
    double left_s = d->stop.max_wall_s - (dct_monotonic_s() - ctx->t0_s);
    bool ok = opt_int(p, "print_level", 0) && opt_str(p, "sb", "yes") &&
              opt_str(p, "hessian_approximation", "limited-memory") && opt_num(p, "limited_memory_init_val", b0) &&
              opt_num(p, "tol", d->ipopt_tol) &&
              // Stop once the cost has settled for two iterations: past that the steps
              // chase integrator noise and spend the budget other starts need.
              opt_num(p, "acceptable_tol", d->ipopt_acceptable_tol) && opt_int(p, "acceptable_iter", 2) &&
              opt_num(p, "acceptable_obj_change_tol", 1e-5) &&
              // ... but never on a point that breaks a limit by more than the strict test allows.
              opt_num(p, "acceptable_constr_viol_tol", 1e-4) && opt_num(p, "acceptable_compl_inf_tol", 1e-4) &&
              opt_int(p, "max_iter", (int)(d->stop.max_iter < 1000000000u ? d->stop.max_iter : 1000000000u)) &&
              // CPU time is a backstop; the wall-time limit is enforced by the callbacks.
              opt_num(p, "max_cpu_time", left_s > 1e-3 ? left_s : 1e-3) &&
              // Keep iterates inside the box: the evaluator is only defined there, and a
              // relaxed bound would make the stencil see a clamped, flat function.
              opt_num(p, "bound_relax_factor", 0.0) && opt_str(p, "honor_original_bounds", "yes") &&
              // A small monotone barrier keeps the first steps in the start's basin instead
              // of pulling them towards the centre of the box.
              opt_str(p, "mu_strategy", "monotone") && opt_num(p, "mu_init", d->ipopt_mu_init);
    ok = ok && SetIntermediateCallback(p, intermediate) != FALSE;
    *status = ok ? IpoptSolve(p, x, gv, &obj, NULL, NULL, NULL, job) : Invalid_Option;
    FreeIpoptProblem(p);
    pthread_mutex_unlock(&ipopt_lock);
    copy_u(x, u0);
    return START_SOLVED;
}

static dct_status ipopt_run(dct_search_ctx *ctx, const char *suffix)
{
    (void)suffix;
    const dct_search_def *d = ctx->def;
    dct_search_result *r = ctx->res;
    double starts[9][DCT_SEARCH_DIM];
    int n_starts = start_points(ctx, starts);
    if (ctx->stopped || n_starts == 0) {
        dct_search_status_append(r, "Ipopt not started: %s", dct_search_stop_reason_name(r->stop_reason));
        r->final = r->best;
        return DCT_OK;
    }
    if (n_starts > (int)d->ipopt_starts) n_starts = (int)d->ipopt_starts;
    // Multi-start: Ipopt is a local method and the cost surface has several basins
    // (results/compare). Each solve runs to convergence; the next start gets what the
    // budget has left (none, when the first solve used it all).
    bool have_final = false, setup_failed = false;
    for (int k = 0; k < n_starts && !ctx->stopped; ++k) {
        ipopt_job job = {.ctx = ctx};
        double u[DCT_SEARCH_DIM] = {starts[k][0], starts[k][1]};
        enum ApplicationReturnStatus s = Invalid_Option;
        start_outcome o = solve_from(&job, u, &s);
        const char *pre = k == 0 ? "Ipopt " : ""; // "; "-separated, start points in normalised u
        if (o == START_NOMEM) {
            dct_search_status_append(r, "%sstart %d: CreateIpoptProblem failed", pre, k + 1);
            r->stop_reason = DCT_SEARCH_STOP_ERROR;
            if (!have_final) r->final = r->best;
            return DCT_ERR_NOMEM;
        }
        if (o != START_SOLVED) {
            dct_search_status_append(r, "%sstart %d u=(%.2g,%.2g): not run (%s)", pre, k + 1, starts[k][0],
                                     starts[k][1], o == START_STOPPED ? "stopped" : "a stencil simulation failed");
            continue;
        }
        if (s == Maximum_CpuTime_Exceeded) dct_search_ctx_stop(ctx, DCT_SEARCH_STOP_WALL_TIME);
        dct_search_status_append(r, "%sstart %d u=(%.2g,%.2g): %s, %d it", pre, k + 1, starts[k][0], starts[k][1],
                                 ipopt_status_name(s), job.iterations);
        if (setup_failure(s)) {
            setup_failed = true; // another start would fail the same way
            break;
        }
        // The solution's TRUE cost: Ipopt optimised smooth_cost; the answer is judged by cost.
        dct_eval e;
        if (dct_search_ctx_request_u(ctx, u, &e) && (!have_final || dct_search_better(ctx->problem, &e, &r->final))) {
            r->final = e;
            have_final = true;
        }
    }
    if (ctx->stopped) dct_search_status_append(r, "stopped by %s", dct_search_stop_reason_name(r->stop_reason));
    if (!have_final) r->final = r->best;
    if (setup_failed) {
        r->stop_reason = DCT_SEARCH_STOP_ERROR;
        return r->n_evals == 0 ? DCT_ERR_VALUE : DCT_OK;
    }
    return DCT_OK;
}

const dct_search_method dct_search_method_ipopt = {
    .info = {.name = "ipopt",
             .takes_suffix = false,
             .summary = "Ipopt on smooth_cost s.t. g <= 0, central differences, L-BFGS, multi-start from a 3x3 grid",
             .params = ipopt_params,
             .param_count = sizeof ipopt_params / sizeof ipopt_params[0]},
    .validate = NULL,
    .run = ipopt_run,
};
