// SPDX-License-Identifier: MIT
/// The simulation's time integrator (sim/integrator.h): CVODES or ARKODE's ERKStep behind
/// one set of calls.
#include "sim/integrator.h"

#include <arkode/arkode.h>
#include <arkode/arkode_erkstep.h>
#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <string.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "sim/nvector_fast.h"

static bool is_erk(const dct_integ *it)
{
    return it->kind == DCT_INTEGRATOR_ERK;
}

dct_status dct_integ_open(dct_integ *it, dct_integrator kind, int n_state, int n_quad)
{
    memset(it, 0, sizeof *it);
    it->kind = kind;
    it->n_state = n_state;
    it->n_quad = n_quad;
    if (SUNContext_Create(NULL, &it->ctx) != 0) {
        it->ctx = NULL;
        return DCT_ERR_SOLVER;
    }
    // ERKStep integrates the quadratures as the last n_quad entries of the state vector.
    it->y = N_VNew_Serial(n_state + (is_erk(it) ? n_quad : 0), it->ctx);
    it->q = is_erk(it) ? NULL : N_VNew_Serial(n_quad, it->ctx);
    if (!it->y || (!is_erk(it) && !it->q)) {
        dct_integ_close(it);
        return DCT_ERR_NOMEM;
    }
    dct_nvector_use_fast_kernels(it->y);
    N_VConst(0.0, it->y);
    it->yd = N_VGetArrayPointer(it->y);
    if (it->q) {
        dct_nvector_use_fast_kernels(it->q);
        N_VConst(0.0, it->q);
        it->qd = N_VGetArrayPointer(it->q);
    } else {
        it->qd = it->yd + n_state;
    }
    return DCT_OK;
}

/// ARKODE's table of each dct_erk_method.
static const ARKODE_ERKTableID erk_tables[DCT_ERK_METHOD_COUNT] = {
    [DCT_ERK_CASH_KARP_6_4_5] = ARKODE_CASH_KARP_6_4_5,
    [DCT_ERK_DORMAND_PRINCE_7_4_5] = ARKODE_DORMAND_PRINCE_7_4_5,
    [DCT_ERK_FEHLBERG_6_4_5] = ARKODE_FEHLBERG_6_4_5,
    [DCT_ERK_BOGACKI_SHAMPINE_4_2_3] = ARKODE_BOGACKI_SHAMPINE_4_2_3,
    [DCT_ERK_ZONNEVELD_5_3_4] = ARKODE_ZONNEVELD_5_3_4,
    [DCT_ERK_ARK436L2SA_6_3_4] = ARKODE_ARK436L2SA_ERK_6_3_4,
    [DCT_ERK_VERNER_8_5_6] = ARKODE_VERNER_8_5_6,
    [DCT_ERK_FEHLBERG_13_7_8] = ARKODE_FEHLBERG_13_7_8,
};

static dct_status start_erk(dct_integ *it, const dct_solver_def *sv, int n_roots, const int *dirs, char *err,
                            size_t err_size)
{
    it->mem = ERKStepCreate(it->cb.rhs_with_quad, 0.0, it->y, it->ctx);
    void *ek = it->mem;
    int flag = ek ? 0 : -1;
    // The handler first, so that a refused setting's text reaches the message, not stderr.
    if (flag == 0) flag = ERKStepSetErrHandlerFn(ek, it->cb.on_error, it->cb.user);
    if (flag == 0) flag = ERKStepSetUserData(ek, it->cb.user);
    if (flag == 0) flag = ERKStepSetTableNum(ek, erk_tables[sv->erk_method]);
    // Cubic Hermite output: it needs only the step's end-point derivatives, which the step
    // has. ARKODE's default (degree 4-5 here) evaluates the right-hand side again at every
    // output time and root-finding trial: 2 more evaluations per trace row.
    if (flag == 0) flag = ERKStepSetInterpolantDegree(ek, 3);
    if (flag == 0) flag = ERKStepWFtolerances(ek, it->cb.weights);
    if (flag == 0) flag = ERKStepSetMaxNumSteps(ek, sv->max_steps);
    if (flag == 0) flag = ERKStepRootInit(ek, n_roots, it->cb.roots);
    if (flag == 0) flag = ERKStepSetRootDirection(ek, (int *)dirs);
    if (flag == 0) flag = ERKStepSetNoInactiveRootWarn(ek);
    if (flag != 0) {
        snprintf(err, err_size, "ARKODE ERKStep set-up failed (flag %d)", flag);
        return DCT_ERR_SOLVER;
    }
    return DCT_OK;
}

static dct_status start_cvode(dct_integ *it, const dct_solver_def *sv, int n_roots, const int *dirs,
                              bool quad_error_control, double quad_rtol, double quad_atol, char *err, size_t err_size)
{
    it->mem = CVodeCreate(it->kind == DCT_INTEGRATOR_ADAMS ? CV_ADAMS : CV_BDF, it->ctx);
    void *cv = it->mem;
    int flag = cv ? CVodeSetErrHandlerFn(cv, it->cb.on_error, it->cb.user) : -1; // first: see start_erk
    if (flag == 0) flag = CVodeInit(cv, it->cb.rhs, 0.0, it->y);
    if (flag == 0) flag = CVodeSetUserData(cv, it->cb.user);
    if (flag == 0) flag = CVodeWFtolerances(cv, it->cb.weights);
    if (flag == 0) flag = CVodeSetMaxNumSteps(cv, sv->max_steps);
    unsigned max_order = sv->max_order;
    if (it->kind == DCT_INTEGRATOR_BDF && max_order > 5) {
        max_order = 5; // BDF's highest order: a run that forces BDF (the regularised law) on a file for Adams
    }
    if (flag == 0 && max_order > 0) flag = CVodeSetMaxOrd(cv, (int)max_order);
    if (flag == 0) {
        if (it->kind == DCT_INTEGRATOR_ADAMS) {
            it->nls = SUNNonlinSol_FixedPoint(it->y, 0, it->ctx);
            flag = it->nls ? CVodeSetNonlinearSolver(cv, it->nls) : -1;
        } else {
            it->a_mat = SUNDenseMatrix(it->n_state, it->n_state, it->ctx);
            it->ls = it->a_mat ? SUNLinSol_Dense(it->y, it->a_mat, it->ctx) : NULL;
            flag = it->ls ? CVodeSetLinearSolver(cv, it->ls, it->a_mat) : -1;
        }
    }
    if (flag == 0) flag = CVodeRootInit(cv, n_roots, it->cb.roots);
    if (flag == 0) flag = CVodeSetRootDirection(cv, (int *)dirs);
    if (flag == 0) flag = CVodeSetNoInactiveRootWarn(cv);
    if (flag == 0) flag = CVodeQuadInit(cv, it->cb.quad_rhs, it->q);
    if (flag == 0 && quad_error_control) {
        flag = CVodeSetQuadErrCon(cv, SUNTRUE);
        if (flag == 0) flag = CVodeQuadSStolerances(cv, quad_rtol, quad_atol);
    }
    if (flag != 0) {
        snprintf(err, err_size, "CVODE set-up failed (flag %d)", flag);
        return DCT_ERR_SOLVER;
    }
    return DCT_OK;
}

dct_status dct_integ_start(dct_integ *it, const dct_integ_callbacks *cb, const dct_solver_def *sv, int n_roots,
                           const int *dirs, bool quad_error_control, double quad_rtol, double quad_atol, char *err,
                           size_t err_size)
{
    it->cb = *cb;
    return is_erk(it) ? start_erk(it, sv, n_roots, dirs, err, err_size)
                      : start_cvode(it, sv, n_roots, dirs, quad_error_control, quad_rtol, quad_atol, err, err_size);
}

int dct_integ_advance(dct_integ *it, double t_target, double t_stop, double *t_ret)
{
    if (is_erk(it)) {
        ERKStepSetStopTime(it->mem, t_stop);
        return ERKStepEvolve(it->mem, t_target, it->y, t_ret, ARK_NORMAL);
    }
    CVodeSetStopTime(it->mem, t_stop);
    return CVode(it->mem, t_target, it->y, t_ret, CV_NORMAL);
}

void dct_integ_sync_quadratures(dct_integ *it)
{
    if (!is_erk(it)) {
        double t = 0.0;
        CVodeGetQuad(it->mem, &t, it->q);
    }
}

void dct_integ_root_info(dct_integ *it, int *found)
{
    if (is_erk(it)) {
        ERKStepGetRootInfo(it->mem, found);
    } else {
        CVodeGetRootInfo(it->mem, found);
    }
}

int dct_integ_restart(dct_integ *it, double t, const int *dirs)
{
    if (is_erk(it)) {
        int flag = ERKStepReInit(it->mem, it->cb.rhs_with_quad, t, it->y);
        return flag == 0 ? ERKStepSetRootDirection(it->mem, (int *)dirs) : flag;
    }
    int flag = CVodeReInit(it->mem, t, it->y);
    if (flag == 0) flag = CVodeQuadReInit(it->mem, it->q);
    return flag == 0 ? CVodeSetRootDirection(it->mem, (int *)dirs) : flag;
}

void dct_integ_add_counters(dct_integ *it, dct_sim_result *r)
{
    long nst = 0, nfe = 0, nfe_ls = 0, nje = 0, nge = 0, netf = 0, ncfn = 0;
    if (is_erk(it)) {
        ERKStepGetNumSteps(it->mem, &nst);
        ERKStepGetNumRhsEvals(it->mem, &nfe);
        ERKStepGetNumGEvals(it->mem, &nge);
        ERKStepGetNumErrTestFails(it->mem, &netf);
    } else {
        CVodeGetNumSteps(it->mem, &nst);
        CVodeGetNumRhsEvals(it->mem, &nfe);
        CVodeGetNumGEvals(it->mem, &nge);
        CVodeGetNumErrTestFails(it->mem, &netf);
        CVodeGetNumNonlinSolvConvFails(it->mem, &ncfn);
        if (it->kind == DCT_INTEGRATOR_BDF) {
            CVodeGetNumJacEvals(it->mem, &nje);
            CVodeGetNumLinRhsEvals(it->mem, &nfe_ls); // difference-quotient Jacobian columns
        }
    }
    r->steps += nst;
    r->rhs_evals += nfe + nfe_ls; // every call of the right-hand side
    r->jac_evals += nje;
    r->root_evals += nge;
    r->err_test_fails += netf;
    r->nonlin_conv_fails += ncfn;
}

void dct_integ_close(dct_integ *it)
{
    if (it->mem) {
        if (is_erk(it)) {
            ERKStepFree(&it->mem);
        } else {
            CVodeFree(&it->mem);
        }
    }
    if (it->ls) SUNLinSolFree(it->ls);
    if (it->a_mat) SUNMatDestroy(it->a_mat);
    if (it->nls) SUNNonlinSolFree(it->nls);
    if (it->y) N_VDestroy(it->y);
    if (it->q) N_VDestroy(it->q);
    if (it->ctx) SUNContext_Free(&it->ctx);
    memset(it, 0, sizeof *it);
}
