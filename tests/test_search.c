// SPDX-License-Identifier: MIT
/// Search methods proved on analytic objectives through the same callback the
/// simulator will use (docs/search.md, "Tests"). Every tolerance is stated where it
/// is asserted; the measured evaluation counts are printed.
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "check.h"
#include "dctcal/search.h"

// Bowl: cost = ((x0 - C0) / S0)^2 + ((x1 - C1) / S1)^2 on [5, 40] x [3, 8].
#define C0    23.7
#define C1    5.13
#define S0    40.0
#define S1    5.0
#define LO0   5.0
#define HI0   40.0
#define LO1   3.0
#define HI1   8.0
#define CELL0 ((HI0 - LO0) / 24.0) // one cell of the 25 x 25 grid
#define CELL1 ((HI1 - LO1) / 24.0)

typedef enum objective_kind {
    KIND_BOWL,         ///< always feasible
    KIND_CONSTRAINED,  ///< 10 (x0 + 4 x1) <= 380 J (active), 6 / x0 <= 0.45 s (inactive)
    KIND_STEPS,        ///< bowl + 0.05 floor(8 dist); smooth_cost = bowl
    KIND_FAIL,         ///< bowl, but x0 > 33 fails (solver) and x1 < 3.4 returns NaN
    KIND_NOISY,        ///< bowl + 1e-4 sin(1e5 x0) in smooth_cost too (gradient-check noise)
    KIND_TWO_WELLS,    ///< a shallow well holding the best start point, a deeper one elsewhere
    KIND_STENCIL_FAIL, ///< bowl, but both x0 neighbours of u = (0.5, 0.5) at the default fd_step fail
    KIND_WIDE_WELLS,   ///< a narrow shallow well, and a deep one wider than a third of the box
} objective_kind;

// Wide wells in normalised u: depth 1 at NARROW (width^2 0.01), depth 1.5 at WIDE (width^2
// 0.05, so it holds DIRECT's first-division point (1/6, 1/2) at 1.5 exp(-0.0011/0.05) = 1.47).
static const double NARROW[2] = {0.8, 0.8}, WIDE[2] = {0.2, 0.5};

// Two wells in normalised u: depth 1 at WELL_A (width 0.2), depth 1.5 at WELL_B (width
// 0.12). On the start grid {0.1, 0.5, 0.9}^2 the best point (0.5, 0.5) lies in A's basin
// and the second best (0.1, 0.1) in B's, the global one.
static const double WELL_A[2] = {0.55, 0.55}, WELL_B[2] = {0.22, 0.20};

typedef struct analytic {
    objective_kind kind;
    unsigned calls;
} analytic;

static double bowl(const double x[2])
{
    double a = (x[0] - C0) / S0, b = (x[1] - C1) / S1;
    return a * a + b * b;
}

static dct_status analytic_objective(void *vctx, const double x[2], dct_eval *out)
{
    analytic *a = vctx;
    ++a->calls;
    double f = bowl(x);
    out->hub_speed_std_rpm = 10.0 * sqrt(f);
    out->stick_slip_count = 0;
    out->friction_loss_j = 50.0 + 10.0 * x[0];
    out->shift_time_s = 0.2 + 3.0 / x[0];
    out->cost = f;
    out->smooth_cost = f;
    out->g[0] = out->friction_loss_j - 1e4;
    out->g[1] = out->shift_time_s - 10.0;
    switch (a->kind) {
    case KIND_BOWL:
        break;
    case KIND_CONSTRAINED:
        out->friction_loss_j = 10.0 * (x[0] + 4.0 * x[1]);
        out->shift_time_s = 6.0 / x[0];
        out->g[0] = out->friction_loss_j - 380.0;
        out->g[1] = out->shift_time_s - 0.45;
        break;
    case KIND_STEPS: {
        double steps = floor(8.0 * sqrt(f));
        out->stick_slip_count = (unsigned)steps;
        out->cost = f + 0.05 * steps;
        break;
    }
    case KIND_FAIL:
        if (x[0] > 33.0) {
            snprintf(out->reason, sizeof out->reason, "CVODE error test failure at t = 0.4 s (synthetic)");
            return DCT_ERR_SOLVER;
        }
        if (x[1] < 3.4) out->cost = NAN; // a broken evaluator: DCT_OK with a NaN cost
        break;
    case KIND_NOISY:
        out->smooth_cost = f + 1e-4 * sin(1e5 * x[0]);
        out->cost = out->smooth_cost;
        break;
    case KIND_STENCIL_FAIL: {
        double u0 = (x[0] - LO0) / (HI0 - LO0), u1 = (x[1] - LO1) / (HI1 - LO1);
        if (fabs(u1 - 0.5) < 1e-9 && fabs(fabs(u0 - 0.5) - 0.03) < 1e-9) {
            snprintf(out->reason, sizeof out->reason, "CVODE convergence failure (synthetic, stencil)");
            return DCT_ERR_SOLVER;
        }
        break;
    }
    case KIND_WIDE_WELLS: {
        double u0 = (x[0] - LO0) / (HI0 - LO0), u1 = (x[1] - LO1) / (HI1 - LO1);
        double da = (u0 - NARROW[0]) * (u0 - NARROW[0]) + (u1 - NARROW[1]) * (u1 - NARROW[1]);
        double db = (u0 - WIDE[0]) * (u0 - WIDE[0]) + (u1 - WIDE[1]) * (u1 - WIDE[1]);
        out->cost = out->smooth_cost = 1.0 - exp(-da / 0.01) - 1.5 * exp(-db / 0.05);
        break;
    }
    case KIND_TWO_WELLS: {
        double u0 = (x[0] - LO0) / (HI0 - LO0), u1 = (x[1] - LO1) / (HI1 - LO1);
        double da = (u0 - WELL_A[0]) * (u0 - WELL_A[0]) + (u1 - WELL_A[1]) * (u1 - WELL_A[1]);
        double db = (u0 - WELL_B[0]) * (u0 - WELL_B[0]) + (u1 - WELL_B[1]) * (u1 - WELL_B[1]);
        out->cost = out->smooth_cost = 1.0 - exp(-da / 0.04) - 1.5 * exp(-db / 0.0144);
        break;
    }
    }
    return DCT_OK;
}

static dct_search_problem make_problem(analytic *a, objective_kind kind)
{
    a->kind = kind;
    a->calls = 0;
    dct_search_problem p = dct_search_problem_default();
    p.name = "analytic";
    p.stage = kind == KIND_CONSTRAINED ? "constrained" : "bowl";
    p.lower[0] = LO0;
    p.upper[0] = HI0;
    p.lower[1] = LO1;
    p.upper[1] = HI1;
    p.objective = analytic_objective;
    p.ctx = a;
    if (kind == KIND_CONSTRAINED) {
        p.constraint_scale[0] = 380.0;
        p.constraint_scale[1] = 0.45;
    }
    return p;
}

static dct_search_def make_def(const char *method, unsigned max_evals)
{
    dct_search_def d = dct_search_def_default();
    snprintf(d.method, sizeof d.method, "%s", method);
    d.stop.max_evals = max_evals;
    return d;
}

/// Every trial's bookkeeping is consistent with the counters; no infeasible best
/// reported as feasible (re-evaluated from scratch).
static void check_result_invariants(const dct_search_problem *p, const dct_search_result *r)
{
    size_t hits = 0, evals = 0;
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        hits += t->cache_hit;
        evals += !t->cache_hit;
        CHECK(t->eval.x[0] >= p->lower[0] && t->eval.x[0] <= p->upper[0]);
        CHECK(t->eval.x[1] >= p->lower[1] && t->eval.x[1] <= p->upper[1]);
    }
    CHECK(hits == r->n_cache_hits);
    CHECK(evals == r->n_evals);
    if (r->feasible) {
        analytic fresh = *(const analytic *)p->ctx;
        dct_eval e;
        memset(&e, 0, sizeof e);
        CHECK(analytic_objective(&fresh, r->best.x, &e) == DCT_OK);
        CHECK(e.g[0] <= 0.0 && e.g[1] <= 0.0);
        CHECK(r->best.feasible && r->best.status == DCT_OK);
        CHECK(r->best.cost == e.cost);
    }
}

static void print_result(const char *test, const dct_search_result *r)
{
    printf("  %-10s %-22s evals %4zu hits %4zu failed %3zu  best (%.6f, %.6f) cost %.3e %s  stop %s  [%s]\n", test,
           r->method, r->n_evals, r->n_cache_hits, r->n_failed, r->best.x[0], r->best.x[1], r->best.cost,
           r->feasible ? "feasible" : "INFEASIBLE", dct_search_stop_reason_name(r->stop_reason), r->method_status);
}

static void registry_should_name_every_method(void)
{
    size_t n = dct_search_method_count();
    CHECK(n == 5);
    const char *expected[] = {"grid", "grid:levels", "nlopt", "nlopt:", "ipopt"};
    for (size_t i = 0; i < n && i < 5; ++i) {
        const dct_search_method_info *m = dct_search_method_at(i);
        CHECK(m && strcmp(m->name, expected[i]) == 0);
        CHECK(m && m->summary && m->summary[0]);
        for (size_t k = 0; m && k < m->param_count; ++k) CHECK(m->params[k].name && m->params[k].doc);
    }
    CHECK(dct_search_method_at(n) == NULL);
    const char *suffix = NULL;
    const dct_search_method_info *m = dct_search_method_find("nlopt:GN_CRS2_LM", &suffix);
    CHECK(m && strcmp(m->name, "nlopt:") == 0 && strcmp(suffix, "GN_CRS2_LM") == 0);
    m = dct_search_method_find("nlopt", &suffix);
    CHECK(m && strcmp(m->name, "nlopt") == 0 && strcmp(suffix, "") == 0);
    CHECK(dct_search_method_find("simplex", NULL) == NULL);
}

static void run_should_reject_bad_definitions_without_evaluating(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    dct_search_result r;
    dct_search_def d = make_def("simplex", 50);
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_REFERENCE);
    CHECK_STR_CONTAINS(r.method_status, "simplex");
    CHECK(r.n_evals == 0 && a.calls == 0 && r.stop_reason == DCT_SEARCH_STOP_ERROR);
    dct_search_result_clear(&r);

    d = make_def("nlopt:GN_NOT_AN_ALGORITHM", 50);
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_REFERENCE);
    CHECK_STR_CONTAINS(r.method_status, "GN_NOT_AN_ALGORITHM");
    dct_search_result_clear(&r);

    // Known by name but not run by every NLopt build (Debian's C-only build has neither StoGO nor
    // the Nocedal L-BFGS): refused before any evaluation, or, where built, a real optimisation.
    const char *optional[] = {"nlopt:GD_STOGO", "nlopt:GN_AGS", "nlopt:LD_LBFGS_NOCEDAL"};
    for (size_t i = 0; i < sizeof optional / sizeof optional[0]; ++i) {
        d = make_def(optional[i], 50);
        a.calls = 0;
        dct_status st = dct_search_run(&p, &d, NULL, NULL, &r);
        CHECK(st == DCT_OK || st == DCT_ERR_REFERENCE);
        if (st == DCT_ERR_REFERENCE) CHECK(r.n_evals == 0 && a.calls == 0 && strstr(r.method_status, "does not run"));
        if (st == DCT_OK) CHECK(r.stop_reason != DCT_SEARCH_STOP_ERROR && r.n_evals > 1);
        dct_search_result_clear(&r);
    }

    // Set-ups NLopt refuses to run, refused before any evaluation: AUGLAG_EQ over a subsidiary
    // without inequality constraints, a CRS population below dimension + 1, a global or
    // nesting algorithm as the local one (it would run alone as the polish).
    struct {
        const char *method, *local;
        unsigned population;
    } refused[] = {{"nlopt:AUGLAG_EQ", "LN_BOBYQA", 0},
                   {"nlopt:GN_CRS2_LM", "LN_COBYLA", 1},
                   {"nlopt", "AUGLAG", 0},
                   {"nlopt", "GN_DIRECT_L", 0}};
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; ++i) {
        d = make_def(refused[i].method, 50);
        snprintf(d.local_algorithm, sizeof d.local_algorithm, "%s", refused[i].local);
        d.population = refused[i].population;
        a.calls = 0;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_REFERENCE);
        CHECK(r.n_evals == 0 && a.calls == 0);
        dct_search_result_clear(&r);
    }
    d = make_def("nlopt:AUGLAG_EQ", 50); // over COBYLA, which takes the inequality limits: runs
    snprintf(d.local_algorithm, sizeof d.local_algorithm, "LN_COBYLA");
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK && r.n_evals > 1);
    dct_search_result_clear(&r);
    a.calls = 0; // the refusals below evaluate nothing again

    d = make_def("grid:levels", 50); // a misspelt NLopt name is refused under any method
    snprintf(d.local_algorithm, sizeof d.local_algorithm, "LN_NOPE");
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_REFERENCE && a.calls == 0);
    dct_search_result_clear(&r);

    d = make_def("nlopt", 50);
    snprintf(d.local_algorithm, sizeof d.local_algorithm, "LN_NOPE");
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_REFERENCE);
    CHECK_STR_CONTAINS(r.method_status, "local_algorithm");
    dct_search_result_clear(&r);

    d = make_def("grid:levels", 50);
    d.levels_x0.count = 3;
    d.levels_x0.value[0] = 10.0;
    d.levels_x0.value[1] = 20.0;
    d.levels_x0.value[2] = 45.0; // outside [5, 40]
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(r.method_status, "levels_x0");
    dct_search_result_clear(&r);
    d.levels_x0.value[2] = 20.0; // repeated: a map's cells need distinct, ordered levels
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(r.method_status, "expected strictly increasing values");
    dct_search_result_clear(&r);

    d = make_def("grid", 50);
    d.grid_n = 1;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(r.method_status, "grid_n");
    dct_search_result_clear(&r);

    dct_search_problem bad = p;
    bad.stage = "early|late";
    d = make_def("grid", 50);
    CHECK(dct_search_run(&bad, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    dct_search_result_clear(&r);
    bad = p;
    bad.lower[1] = 8.0; // lower == upper
    CHECK(dct_search_run(&bad, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(r.method_status, "bounds of x1");
    dct_search_result_clear(&r);
    bad = p;
    bad.constraint_scale[1] = 0.0;
    CHECK(dct_search_run(&bad, &d, NULL, NULL, &r) == DCT_ERR_VALUE);
    dct_search_result_clear(&r);
    CHECK(a.calls == 0);
}

static void def_set_should_parse_check_and_format(void)
{
    dct_search_def d = dct_search_def_default();
    char msg[256], buf[256];
    CHECK(dct_search_def_set(&d, "grid_n", "31", msg, sizeof msg) == DCT_OK && d.grid_n == 31);
    CHECK(dct_search_def_set(&d, "grid_n", "1", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "grid_n");
    CHECK(dct_search_def_set(&d, "grid_n", "2.5", msg, sizeof msg) == DCT_ERR_VALUE);
    // Whole numbers as on the rest of the command line (docs/cli.md "Numbers"): digits only.
    static const char *const not_whole[] = {"31.0", "3.1e1", "+31", "031", "-0", " 31", "31 ", "0x1f", ""};
    for (size_t i = 0; i < sizeof not_whole / sizeof not_whole[0]; ++i) {
        CHECK(dct_search_def_set(&d, "grid_n", not_whole[i], msg, sizeof msg) == DCT_ERR_VALUE);
        CHECK_STR_CONTAINS(msg, "expected an integer in 2..10000");
        CHECK(d.grid_n == 31);
    }
    // A signed zero is read as 0 (the tables' note printed "cost noise -0").
    CHECK(dct_search_def_set(&d, "cost_noise_rel", "-0", msg, sizeof msg) == DCT_OK && d.cost_noise_rel == 0.0 &&
          !signbit(d.cost_noise_rel));
    CHECK(dct_search_def_set(&d, "cost_noise_rel", "0.2", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "expected a number in 0..0.1");                              // not 0.10000000000000001
    CHECK(dct_search_def_set(&d, "levels_x0", "10,", msg, sizeof msg) == DCT_ERR_VALUE); // an empty last item
    CHECK(dct_search_def_set(&d, "fd_step", "2.385e-3", msg, sizeof msg) == DCT_OK && d.fd_step == 2.385e-3);
    CHECK(dct_search_def_set(&d, "fd_step", "0.5", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK(dct_search_def_set(&d, "max_evals", "60", msg, sizeof msg) == DCT_OK && d.stop.max_evals == 60);
    CHECK(dct_search_def_set(&d, "seed", "4242", msg, sizeof msg) == DCT_OK && d.seed == 4242UL);
    CHECK(dct_search_def_set(&d, "ipopt_grid_start", "false", msg, sizeof msg) == DCT_OK && !d.ipopt_grid_start);
    CHECK(dct_search_def_set(&d, "ipopt_grid_start", "maybe", msg, sizeof msg) == DCT_ERR_VALUE);
    // Booleans as in the problem file: true/false, yes/no, on/off in any case; not 1/0 or "".
    CHECK(dct_search_def_set(&d, "warm_start", "Yes", msg, sizeof msg) == DCT_OK && d.warm_start);
    CHECK(dct_search_def_set(&d, "warm_start", "OFF", msg, sizeof msg) == DCT_OK && !d.warm_start);
    CHECK(dct_search_def_set(&d, "warm_start", "on", msg, sizeof msg) == DCT_OK && d.warm_start);
    CHECK(dct_search_def_set(&d, "warm_start", "no", msg, sizeof msg) == DCT_OK && !d.warm_start);
    CHECK(dct_search_def_set(&d, "warm_start", "1", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "expected true or false (or yes/no, on/off)");
    CHECK(dct_search_def_set(&d, "warm_start", "0", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK(dct_search_def_set(&d, "warm_start", "", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK(dct_search_def_set(&d, "warm_start", "truex", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK(dct_search_def_set(&d, "method", "nlopt:GN_CRS2_LM", msg, sizeof msg) == DCT_OK);
    CHECK(strcmp(d.method, "nlopt:GN_CRS2_LM") == 0);
    CHECK(dct_search_def_set(&d, "levels_x0", "10,20,35", msg, sizeof msg) == DCT_OK);
    CHECK(d.levels_x0.count == 3 && d.levels_x0.value[2] == 35.0);
    CHECK(dct_search_def_set(&d, "levels_x1", "4,five", msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "five");
    CHECK(dct_search_def_set(&d, "no_such_param", "1", msg, sizeof msg) == DCT_ERR_REFERENCE);
    CHECK_STR_CONTAINS(msg, "no_such_param");
    // The manifest sees every effective value.
    const dct_search_method_info *g = dct_search_method_find("grid:levels", NULL);
    CHECK(strcmp(dct_search_param_format(&d, &g->params[0], buf, sizeof buf), "10,20,35") == 0);
    size_t nc = 0;
    const dct_search_param *common = dct_search_common_params(&nc);
    CHECK(nc >= 8);
    for (size_t i = 0; i < nc; ++i) {
        if (strcmp(common[i].name, "seed") == 0)
            CHECK(strcmp(dct_search_param_format(&d, &common[i], buf, sizeof buf), "4242") == 0);
        if (strcmp(common[i].name, "max_evals") == 0)
            CHECK(strcmp(dct_search_param_format(&d, &common[i], buf, sizeof buf), "60") == 0);
    }
}

/// (1) smooth bowl: every method finds (23.7, 5.13).
static void methods_should_find_the_bowl_minimum(void)
{
    printf("bowl, optimum (%.2f, %.2f):\n", C0, C1);
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    dct_search_result r;

    // Grid 25 x 25: every point evaluated, best within one cell.
    dct_search_def d = make_def("grid", 1000);
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("bowl", &r);
    CHECK(r.n_evals == 625 && r.n_trials == 625 && a.calls == 625);
    CHECK(fabs(r.best.x[0] - C0) <= CELL0 && fabs(r.best.x[1] - C1) <= CELL1);
    CHECK(r.feasible && r.stop_reason == DCT_SEARCH_STOP_METHOD);
    CHECK(r.final.x[0] == r.best.x[0] && r.final.x[1] == r.best.x[1]);
    check_result_invariants(&p, &r);
    dct_search_result_clear(&r);

    // The paper's 3 x 3 levels: 9 points, best is the level pair nearest the optimum.
    d = make_def("grid:levels", 1000);
    const double l0[3] = {10.0, 20.0, 35.0}, l1[3] = {4.0, 5.5, 7.0};
    d.levels_x0.count = d.levels_x1.count = 3;
    memcpy(d.levels_x0.value, l0, sizeof l0);
    memcpy(d.levels_x1.value, l1, sizeof l1);
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("bowl", &r);
    CHECK(r.n_evals == 9);
    CHECK(r.best.x[0] == 20.0 && r.best.x[1] == 5.5);
    dct_search_result_clear(&r);

    // NLopt methods: budget 60 real evaluations each; tolerance 1 % of each range
    // (0.35 bar/s, 0.05 bar), i.e. far below a calibration table's resolution.
    const char *nlopt_methods[] = {"nlopt", "nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L", "nlopt:LN_COBYLA",
                                   "nlopt:LN_SBPLX"};
    for (size_t i = 0; i < sizeof nlopt_methods / sizeof nlopt_methods[0]; ++i) {
        d = make_def(nlopt_methods[i], 60);
        a.calls = 0;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        print_result("bowl", &r);
        CHECK(r.n_evals <= 60 && r.n_evals == a.calls);
        CHECK_NEAR(r.best.x[0], C0, 0.01 * (HI0 - LO0));
        CHECK_NEAR(r.best.x[1], C1, 0.01 * (HI1 - LO1));
        CHECK(r.feasible);
        check_result_invariants(&p, &r);
        dct_search_result_clear(&r);
    }

    // Ipopt: tolerance 1e-3 of each range (gradient method on an exact quadratic).
    d = make_def("ipopt", 200);
    a.calls = 0;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("bowl", &r);
    CHECK(strstr(r.method_status, "Solve_Succeeded") || strstr(r.method_status, "Solved_To_Acceptable_Level"));
    CHECK_NEAR(r.final.x[0], C0, 1e-3 * (HI0 - LO0));
    CHECK_NEAR(r.final.x[1], C1, 1e-3 * (HI1 - LO1));
    CHECK_NEAR(r.best.x[0], C0, 1e-3 * (HI0 - LO0));
    CHECK_NEAR(r.best.x[1], C1, 1e-3 * (HI1 - LO1));
    CHECK(r.n_evals == a.calls && r.n_evals <= 200);
    size_t start = 0;
    for (size_t i = 0; i < r.n_trials; ++i) start += r.trials[i].phase == DCT_SEARCH_PHASE_START;
    CHECK(start == 9);

    check_result_invariants(&p, &r);
    dct_search_result_clear(&r);

    // Ipopt from the centre instead of the 3 x 3 grid.
    d = make_def("ipopt", 200);
    d.ipopt_grid_start = false;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("bowl", &r);
    CHECK(r.trials[0].eval.x[0] == 0.5 * (LO0 + HI0) && r.trials[0].eval.x[1] == 0.5 * (LO1 + HI1));
    CHECK_NEAR(r.final.x[0], C0, 1e-3 * (HI0 - LO0));
    CHECK_NEAR(r.final.x[1], C1, 1e-3 * (HI1 - LO1));
    dct_search_result_clear(&r);
}

/// Every NLopt algorithm that is not tested for accuracy above still runs through the
/// interface: finishes, stays in budget, returns a feasible point near the optimum.
static void every_nlopt_algorithm_should_run_through_the_interface(void)
{
    printf("NLopt conformance on the bowl (budget 300, tolerance 5 %% of each range):\n");
    const char *names[] = {"GN_DIRECT",       "GN_DIRECT_L_RAND", "GN_ORIG_DIRECT_L", "GN_CRS2_LM", "GN_ISRES",
                           "GN_ESCH",         "GN_MLSL_LDS",      "G_MLSL_LDS",       "LN_PRAXIS",  "LN_NEWUOA",
                           "LN_NEWUOA_BOUND", "LN_NELDERMEAD",    "LN_AUGLAG",        "AUGLAG",     "LD_MMA",
                           "LD_SLSQP",        "LD_LBFGS",         "LD_CCSAQ",         "LD_TNEWTON", "LD_VAR2"};
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        char method[64];
        snprintf(method, sizeof method, "nlopt:%s", names[i]);
        dct_search_def d = make_def(method, 300);
        snprintf(d.local_algorithm, sizeof d.local_algorithm, "LN_BOBYQA");
        dct_search_result r;
        a.calls = 0;
        dct_status st = dct_search_run(&p, &d, NULL, NULL, &r);
        print_result("conform", &r);
        CHECK(st == DCT_OK);
        CHECK(r.n_evals <= 300 && r.n_evals == a.calls);
        CHECK(r.feasible);
        CHECK_NEAR(r.best.x[0], C0, 0.05 * (HI0 - LO0));
        CHECK_NEAR(r.best.x[1], C1, 0.05 * (HI1 - LO1));
        check_result_invariants(&p, &r);
        dct_search_result_clear(&r);
    }
}

/// (2) the unconstrained optimum violates the loss limit: min bowl s.t.
/// x0 + 4 x1 <= 38. Analytic: with a = (x0 - C0)/S0, b = (x1 - C1)/S1 the limit is
/// 40 a + 20 b <= -6.22, so (a, b) = -6.22 (40, 20) / 2000, x* = (18.724, 4.819).
static void methods_should_respect_the_limits(void)
{
    const double xs0 = C0 - 6.22 * 40.0 / 2000.0 * S0, xs1 = C1 - 6.22 * 20.0 / 2000.0 * S1;
    printf("constrained, optimum (%.4f, %.4f):\n", xs0, xs1);
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_CONSTRAINED);
    struct {
        const char *method;
        unsigned budget;
        double tol_frac; ///< tolerance as a fraction of each range
    } cases[] = {
        {"grid", 1000, 1.0 / 24.0}, // one cell
        {"nlopt", 100, 0.01},
        {"nlopt:LN_COBYLA", 100, 0.01},
        {"nlopt:LN_BOBYQA", 100, 0.01},   // inside AUGLAG (no constraint support of its own)
        {"nlopt:GN_DIRECT_L", 100, 0.01}, // fixed penalty, w = 2
        {"nlopt:GN_ISRES", 300, 0.03},
        {"ipopt", 200, 1e-3},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        dct_search_def d = make_def(cases[i].method, cases[i].budget);
        dct_search_result r;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        print_result("limits", &r);
        CHECK(r.feasible);
        CHECK(r.best.g[0] <= 0.0 && r.best.g[1] <= 0.0);
        CHECK_NEAR(r.best.x[0], xs0, cases[i].tol_frac * (HI0 - LO0));
        CHECK_NEAR(r.best.x[1], xs1, cases[i].tol_frac * (HI1 - LO1));
        // Near the limit: the loss limit is active at the answer (within 2 %).
        CHECK(r.best.g[0] > -0.02 * 380.0);
        check_result_invariants(&p, &r);
        // No infeasible trial was ever the best.
        for (size_t k = 0; k < r.n_trials; ++k)
            if (!r.trials[k].eval.feasible)
                CHECK(!(r.trials[k].eval.x[0] == r.best.x[0] && r.trials[k].eval.x[1] == r.best.x[1]));
        dct_search_result_clear(&r);
    }

    // A box where every point violates the limit: the best is the least infeasible
    // one and is reported as infeasible.
    dct_search_problem tight = p;
    tight.lower[0] = 30.0;
    tight.lower[1] = 6.0; // x0 + 4 x1 >= 54 > 38 everywhere
    dct_search_def d = make_def("grid", 1000);
    d.grid_n = d.grid_m = 5;
    dct_search_result r;
    CHECK(dct_search_run(&tight, &d, NULL, NULL, &r) == DCT_OK);
    CHECK(!r.feasible && r.found && !r.best.feasible);
    CHECK(r.best.x[0] == 30.0 && r.best.x[1] == 6.0);
    dct_search_result_clear(&r);
    d = make_def("nlopt", 60);
    CHECK(dct_search_run(&tight, &d, NULL, NULL, &r) == DCT_OK);
    CHECK(!r.feasible && !r.best.feasible);
    dct_search_result_clear(&r);
}

/// (3) partly discrete: cost = bowl + 0.05 floor(8 dist), smooth_cost = bowl.
static void ipopt_should_use_the_surrogate_and_report_the_true_cost(void)
{
    printf("partly discrete (steps of 0.05 in the true cost only):\n");
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_STEPS);
    dct_search_def d = make_def("ipopt", 200);
    dct_search_result r;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("steps", &r);
    CHECK(strstr(r.method_status, "Solve_Succeeded") || strstr(r.method_status, "Solved_To_Acceptable_Level"));
    CHECK_NEAR(r.final.x[0], C0, 1e-3 * (HI0 - LO0));
    CHECK_NEAR(r.final.x[1], C1, 1e-3 * (HI1 - LO1));
    // The reported true cost is exactly the callback's true cost at that point.
    analytic fresh = {.kind = KIND_STEPS};
    dct_eval e;
    memset(&e, 0, sizeof e);
    CHECK(analytic_objective(&fresh, r.final.x, &e) == DCT_OK);
    CHECK(r.final.cost == e.cost);
    CHECK(r.final.smooth_cost == bowl(r.final.x));
    CHECK(r.final.cost == bowl(r.final.x) + 0.05 * floor(8.0 * sqrt(bowl(r.final.x))));
    dct_search_result_clear(&r);

    // The derivative-free default copes with the steps as well (1 % of each range).
    d = make_def("nlopt", 60);
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("steps", &r);
    CHECK_NEAR(r.best.x[0], C0, 0.01 * (HI0 - LO0));
    CHECK_NEAR(r.best.x[1], C1, 0.01 * (HI1 - LO1));
    dct_search_result_clear(&r);
}

/// Ipopt is local: from the best start point it stays in the shallow well; the second
/// start (the next best grid point) reaches the deeper one within the same budget.
static void ipopt_multistart_should_leave_the_basin_of_the_best_start_point(void)
{
    printf("two wells (Ipopt multi-start, budget 120):\n");
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_TWO_WELLS);
    const double centre[2][2] = {{WELL_A[0], WELL_A[1]}, {WELL_B[0], WELL_B[1]}};
    for (unsigned starts = 1; starts <= 2; ++starts) {
        dct_search_def d = make_def("ipopt", 120);
        d.ipopt_starts = starts;
        dct_search_result r;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        print_result("two-wells", &r);
        const double *c = centre[starts - 1];
        // The wells' own pull shifts each minimum by < 1e-3 of a range from its centre.
        CHECK_NEAR((r.final.x[0] - LO0) / (HI0 - LO0), c[0], 2e-3);
        CHECK_NEAR((r.final.x[1] - LO1) / (HI1 - LO1), c[1], 2e-3);
        CHECK(r.final.cost < (starts == 1 ? 0.01 : -0.49));
        CHECK(r.n_evals <= 120);
        check_result_invariants(&p, &r);
        dct_search_result_clear(&r);
    }
}

static dct_eval seed_at(const double u[2])
{
    dct_eval e;
    memset(&e, 0, sizeof e);
    e.x[0] = LO0 + u[0] * (HI0 - LO0);
    e.x[1] = LO1 + u[1] * (HI1 - LO1);
    return e;
}

/// A warm start seeded in the wrong well still ends in the global one (its global safeguard
/// samples DIRECT's first division, which lies in the wide well), within the warm budget; a
/// seed in the right well ends there too; with warm_start off the seeds are ignored (the
/// run repeats the cold run's evaluations exactly); a seed beside a bowl's minimum reaches it.
static void warm_start_should_leave_a_wrong_seed_for_the_global_well(void)
{
    printf("wide wells (warm start):\n");
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_WIDE_WELLS);
    const double centre[2][2] = {{NARROW[0], NARROW[1]}, {WIDE[0], WIDE[1]}};
    for (int s = 0; s < 2; ++s) {
        dct_eval seed = seed_at(centre[s]);
        p.seeds = &seed;
        p.seed_count = 1;
        dct_search_def d = make_def("nlopt", 60);
        d.warm_start = d.noise_stop = true; // opt-in (docs/calibration.md)
        dct_search_result r;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        print_result(s == 0 ? "seed in the narrow well" : "seed in the wide well", &r);
        // The narrow well's pull on the wide one's minimum: 1 exp(-0.45/0.01) ~ 3e-20, none.
        // COBYLA stops within xtol 1e-4 or when gains fall below 5e-5 x 0.5: |du| ~ 1e-3.
        CHECK_NEAR((r.best.x[0] - LO0) / (HI0 - LO0), WIDE[0], 1e-2);
        CHECK_NEAR((r.best.x[1] - LO1) / (HI1 - LO1), WIDE[1], 1e-2);
        CHECK(r.best.cost < -0.499);
        // Seed in the right well: the warm budget; in the wrong one the second polish may use
        // the cold budget.
        CHECK(r.n_evals <= (s == 1 ? d.warm_max_evals : d.stop.max_evals));
        check_result_invariants(&p, &r);
        dct_search_result_clear(&r);
    }
    // Off: the same evaluations as a run without seeds.
    dct_eval seed = seed_at(centre[0]);
    dct_search_def d = make_def("nlopt", 60);
    d.warm_start = false;
    d.noise_stop = false;
    dct_search_result with, without;
    p.seeds = &seed;
    p.seed_count = 1;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &with) == DCT_OK);
    p.seeds = NULL;
    p.seed_count = 0;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &without) == DCT_OK);
    CHECK(with.n_trials == without.n_trials);
    for (size_t i = 0; i < with.n_trials && i < without.n_trials; ++i)
        CHECK(memcmp(with.trials[i].eval.x, without.trials[i].eval.x, sizeof with.trials[i].eval.x) == 0);
    dct_search_result_clear(&with);
    dct_search_result_clear(&without);
    // Shifted bowl: a seed 0.1 of each range from the minimum.
    p = make_problem(&a, KIND_BOWL);
    const double near[2] = {(C0 - LO0) / (HI0 - LO0) + 0.1, (C1 - LO1) / (HI1 - LO1) - 0.1};
    seed = seed_at(near);
    p.seeds = &seed;
    p.seed_count = 1;
    d = make_def("nlopt", 60);
    d.warm_start = d.noise_stop = true;
    dct_search_result r;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("bowl, seed beside the minimum", &r);
    // Within one cell of the dense grid (what the cold search is held to, methods_should_find...).
    CHECK(fabs(r.best.x[0] - C0) < CELL0 && fabs(r.best.x[1] - C1) < CELL1);
    CHECK(r.n_evals <= d.warm_max_evals);
    dct_search_result_clear(&r);
}

/// A start whose own gradient stencil cannot be simulated is skipped, not fatal: the next
/// start runs and finds the optimum, and the run ends normally.
static void ipopt_should_skip_a_start_whose_stencil_fails(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_STENCIL_FAIL);
    dct_search_def d = make_def("ipopt", 200);
    dct_search_result r;
    CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
    print_result("stencil-fail", &r);
    CHECK_STR_CONTAINS(r.method_status, "start 1 u=(0.5,0.5): not run (a stencil simulation failed)");
    CHECK_STR_CONTAINS(r.method_status, "start 2");
    CHECK(r.stop_reason == DCT_SEARCH_STOP_METHOD);
    CHECK(r.n_failed == 2);
    CHECK_NEAR(r.final.x[0], C0, 1e-3 * (HI0 - LO0));
    CHECK_NEAR(r.final.x[1], C1, 1e-3 * (HI1 - LO1));
    check_result_invariants(&p, &r);
    dct_search_result_clear(&r);
}

static void cache_should_never_evaluate_a_point_twice(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    dct_search_cache *c = dct_search_cache_create(0);
    CHECK(c != NULL);
    dct_search_def d = make_def("grid", 1000);
    dct_search_result r1, r2;
    CHECK(dct_search_run(&p, &d, c, NULL, &r1) == DCT_OK);
    CHECK(r1.n_evals == 625 && r1.n_cache_hits == 0);
    CHECK(dct_search_run(&p, &d, c, NULL, &r2) == DCT_OK);
    CHECK(r2.n_evals == 0 && r2.n_cache_hits == 625 && a.calls == 625);
    CHECK(r2.best.x[0] == r1.best.x[0] && r2.best.x[1] == r1.best.x[1] && r2.best.cost == r1.best.cost);
    CHECK(r2.trials[0].cache_hit);
    dct_search_cache_stats s = dct_search_cache_get_stats(c);
    CHECK(s.entries == 625 && s.evaluations == 625 && s.hits >= 625);
    dct_search_result_clear(&r1);
    dct_search_result_clear(&r2);

    // Another method on the same cache reuses coincident points: DIRECT's first
    // sample is the centre u = (1/2, 1/2) = grid node (12, 12).
    d = make_def("nlopt:GN_DIRECT_L", 40);
    CHECK(dct_search_run(&p, &d, c, NULL, &r1) == DCT_OK);
    CHECK(r1.n_cache_hits >= 1 && r1.trials[0].cache_hit);
    dct_search_result_clear(&r1);

    // Exact bit pattern: x and nextafter(x) are different keys.
    dct_eval e;
    memset(&e, 0, sizeof e);
    e.x[0] = 23.7;
    e.x[1] = 5.13;
    e.cost = 2.385;
    dct_search_cache *k = dct_search_cache_create(0);
    CHECK(dct_search_cache_insert(k, &e) == DCT_OK);
    double same[2] = {23.7, 5.13}, next0[2] = {nextafter(23.7, 100.0), 5.13}, next1[2] = {23.7, nextafter(5.13, 0.0)};
    double neg0[2] = {-0.0, 5.13}, pos0[2] = {0.0, 5.13};
    dct_eval got;
    CHECK(dct_search_cache_lookup(k, same, &got) && got.cost == 2.385);
    CHECK(!dct_search_cache_lookup(k, next0, NULL));
    CHECK(!dct_search_cache_lookup(k, next1, NULL));
    e.x[0] = 0.0;
    CHECK(dct_search_cache_insert(k, &e) == DCT_OK);
    CHECK(dct_search_cache_lookup(k, pos0, NULL) && !dct_search_cache_lookup(k, neg0, NULL));
    // Growth keeps every key.
    for (int i = 0; i < 5000; ++i) {
        e.x[0] = 5.0 + 1e-3 * i;
        e.cost = i;
        CHECK(dct_search_cache_insert(k, &e) == DCT_OK);
    }
    int bad = 0;
    for (int i = 0; i < 5000; ++i) {
        double x[2] = {5.0 + 1e-3 * i, 5.13};
        bad += !(dct_search_cache_lookup(k, x, &got) && got.cost == i);
    }
    CHECK(bad == 0);
    CHECK(dct_search_cache_get_stats(k).entries == 5002);
    dct_search_cache_destroy(k);
    dct_search_cache_destroy(c);
    dct_search_cache_destroy(NULL);
}

static bool in_fail_region(const double x[2])
{
    return x[0] > 33.0 || x[1] < 3.4;
}

static void failed_evaluations_should_be_penalised_counted_and_avoided(void)
{
    printf("failure region x0 > 33 (solver error) or x1 < 3.4 (NaN cost):\n");
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_FAIL);
    const char *methods[] = {"grid", "nlopt", "nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L", "nlopt:GN_CRS2_LM", "ipopt"};
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; ++i) {
        dct_search_def d = make_def(methods[i], i == 0 ? 1000 : 120);
        dct_search_result r;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        print_result("failures", &r);
        CHECK(r.found && r.feasible && !in_fail_region(r.best.x));
        CHECK_NEAR(r.best.x[0], C0, 0.05 * (HI0 - LO0));
        CHECK_NEAR(r.best.x[1], C1, 0.05 * (HI1 - LO1));
        size_t failed = 0;
        for (size_t k = 0; k < r.n_trials; ++k) {
            const dct_eval *e = &r.trials[k].eval;
            if (e->status == DCT_OK) continue;
            failed += !r.trials[k].cache_hit;
            CHECK(in_fail_region(e->x));
            CHECK(e->cost == p.failure_cost && e->smooth_cost == p.failure_cost && !e->feasible);
            CHECK(e->g[0] == p.constraint_scale[0] && e->g[1] == p.constraint_scale[1]);
            CHECK(e->reason[0] != '\0');
            if (e->status == DCT_ERR_SOLVER)
                CHECK_STR_CONTAINS(e->reason, "CVODE");
            else
                CHECK(e->status == DCT_ERR_VALUE && strstr(e->reason, "non-finite") != NULL);
        }
        CHECK(failed == r.n_failed);
        if (i == 0) {
            // grid: 25 x 25 nodes with x0 > 33 (x0 = 34.167.. 40: 5 columns) or
            // x1 < 3.4 (x1 = 3, 3.208: 2 rows): 5 * 25 + 2 * 20 = 165.
            CHECK(r.n_failed == 165);
        }
        dct_search_result_clear(&r);
    }
}

static bool same_sequence(const dct_search_result *a, const dct_search_result *b)
{
    if (a->n_trials != b->n_trials) return false;
    for (size_t i = 0; i < a->n_trials; ++i)
        if (memcmp(a->trials[i].eval.x, b->trials[i].eval.x, sizeof a->trials[i].eval.x) != 0) return false;
    return true;
}

static void fixed_seed_should_repeat_the_evaluation_sequence(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    const char *methods[] = {"nlopt:GN_CRS2_LM", "nlopt:GN_ISRES", "nlopt:GN_ESCH", "nlopt:GN_DIRECT_L_RAND"};
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; ++i) {
        dct_search_def d = make_def(methods[i], 80);
        dct_search_result r1, r2, r3, r4;
        d.seed = 2385;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r1) == DCT_OK);
        d.seed = 77;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r3) == DCT_OK);
        d.seed = 2385;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r2) == DCT_OK);
        CHECK(r1.n_trials > 10);
        CHECK(same_sequence(&r1, &r2));  // same seed, identical sequence, bit for bit
        CHECK(!same_sequence(&r1, &r3)); // the seed is really used
        CHECK(r1.best.cost == r2.best.cost);
        // Same seed again after other NLopt work: the seed is set before each run.
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r4) == DCT_OK);
        CHECK(same_sequence(&r1, &r4));
        printf("  determinism %-24s %zu trials, identical for seed 2385: %s\n", methods[i], r1.n_trials,
               same_sequence(&r1, &r2) ? "yes" : "NO");
        dct_search_result_clear(&r1);
        dct_search_result_clear(&r2);
        dct_search_result_clear(&r3);
        dct_search_result_clear(&r4);
    }
}

typedef struct slow {
    analytic inner;
    long sleep_ns;
} slow;

static dct_status slow_objective(void *vctx, const double x[2], dct_eval *out)
{
    slow *s = vctx;
    struct timespec ts = {0, s->sleep_ns};
    nanosleep(&ts, NULL);
    return analytic_objective(&s->inner, x, out);
}

static void budget_and_wall_time_should_stop_every_method(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    const char *methods[] = {"grid", "nlopt", "nlopt:GN_DIRECT_L", "nlopt:LN_COBYLA", "nlopt:GN_CRS2_LM", "ipopt"};
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; ++i) {
        dct_search_def d = make_def(methods[i], 7);
        dct_search_result r;
        a.calls = 0;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        CHECK(r.n_evals == 7 && a.calls == 7);
        CHECK(r.stop_reason == DCT_SEARCH_STOP_BUDGET);
        CHECK(r.found);
        dct_search_result_clear(&r);
    }
    slow s = {.inner = {.kind = KIND_BOWL}, .sleep_ns = 10 * 1000 * 1000};
    p.objective = slow_objective;
    p.ctx = &s;
    for (size_t i = 0; i < sizeof methods / sizeof methods[0]; ++i) {
        dct_search_def d = make_def(methods[i], 1000);
        d.stop.max_wall_s = 0.1; // about 10 evaluations of 10 ms
        dct_search_result r;
        CHECK(dct_search_run(&p, &d, NULL, NULL, &r) == DCT_OK);
        CHECK(r.stop_reason == DCT_SEARCH_STOP_WALL_TIME);
        CHECK(r.n_evals >= 3 && r.n_evals <= 12);
        CHECK(r.wall_s < 0.5);
        printf("  wall time 0.1 s %-20s evals %zu, %.3f s, [%s]\n", methods[i], r.n_evals, r.wall_s, r.method_status);
        dct_search_result_clear(&r);
    }
}

static void gradient_should_match_the_analytic_bowl(void)
{
    analytic a;
    dct_search_problem p = make_problem(&a, KIND_BOWL);
    // High-entropy interior points, a point on each bound (one-sided branch).
    const double pts[][2] = {{23.85, 6.385}, {7.31, 3.77}, {38.2, 7.9}, {5.0, 5.13}, {40.0, 8.0}, {11.1, 3.0}};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; ++i) {
        double g[2];
        CHECK(dct_search_gradient(&p, NULL, pts[i], 1e-3, g) == DCT_OK);
        double ga[2] = {2.0 * (pts[i][0] - C0) / (S0 * S0), 2.0 * (pts[i][1] - C1) / (S1 * S1)};
        double scale = fmax(fabs(ga[0]), fabs(ga[1]));
        CHECK_NEAR(g[0], ga[0], 1e-6 * scale);
        CHECK_NEAR(g[1], ga[1], 1e-6 * scale);
        dct_gradient_check gc;
        CHECK(dct_search_gradient_check(&p, NULL, pts[i], 1e-3, &gc) == DCT_OK);
        CHECK(gc.max_rel_error < 1e-6);
        CHECK_NEAR(gc.richardson[0], ga[0], 1e-6 * scale);
    }
    // The check flags an evaluator whose noise dominates at the step.
    analytic n;
    dct_search_problem noisy = make_problem(&n, KIND_NOISY);
    dct_gradient_check gc;
    CHECK(dct_search_gradient_check(&noisy, NULL, pts[0], 1e-3, &gc) == DCT_OK);
    printf("  gradient check: bowl max rel error < 1e-6; noisy evaluator %.3g\n", gc.max_rel_error);
    CHECK(gc.max_rel_error > 1e-3);
    // Errors are values.
    double g[2];
    double outside[2] = {41.0, 5.0};
    CHECK(dct_search_gradient(&p, NULL, outside, 1e-3, g) == DCT_ERR_VALUE);
    CHECK(dct_search_gradient(&p, NULL, pts[0], 0.0, g) == DCT_ERR_VALUE);
    analytic f;
    dct_search_problem failing = make_problem(&f, KIND_FAIL);
    double in_region[2] = {35.0, 5.0};
    CHECK(dct_search_gradient(&failing, NULL, in_region, 1e-3, g) == DCT_ERR_SOLVER);
    // Cached: the second call evaluates nothing.
    dct_search_cache *c = dct_search_cache_create(16);
    a.calls = 0;
    CHECK(dct_search_gradient(&p, c, pts[0], 1e-3, g) == DCT_OK);
    unsigned first = a.calls;
    CHECK(dct_search_gradient(&p, c, pts[0], 1e-3, g) == DCT_OK);
    CHECK(first == 5 && a.calls == first);
    dct_search_cache_destroy(c);
}

typedef struct thread_job {
    const char *method;
    dct_search_result result;
    dct_status status;
} thread_job;

static void *thread_run(void *varg)
{
    thread_job *j = varg;
    analytic a; // one evaluator context per thread, like one simulation data object
    dct_search_problem p = make_problem(&a, KIND_CONSTRAINED);
    dct_search_def d = make_def(j->method, 150);
    j->status = dct_search_run(&p, &d, NULL, NULL, &j->result);
    return NULL;
}

/// Parallel runs (one per life stage in the product) give the same answers as
/// sequential ones: NLopt's RNG is per thread and seeded per run, Ipopt is serialised.
static void concurrent_runs_should_match_sequential_runs(void)
{
    const char *methods[] = {"nlopt:GN_CRS2_LM", "ipopt", "nlopt", "nlopt:GN_ISRES", "ipopt", "nlopt:GN_CRS2_LM"};
    enum {
        N = sizeof methods / sizeof methods[0]
    };
    thread_job seq[N], par[N];
    pthread_t t[N];
    for (int i = 0; i < N; ++i) {
        seq[i] = (thread_job){.method = methods[i]};
        thread_run(&seq[i]);
    }
    for (int i = 0; i < N; ++i) {
        par[i] = (thread_job){.method = methods[i]};
        CHECK(pthread_create(&t[i], NULL, thread_run, &par[i]) == 0);
    }
    for (int i = 0; i < N; ++i) pthread_join(t[i], NULL);
    for (int i = 0; i < N; ++i) {
        CHECK(seq[i].status == DCT_OK && par[i].status == DCT_OK);
        CHECK(same_sequence(&seq[i].result, &par[i].result));
        CHECK(seq[i].result.best.cost == par[i].result.best.cost);
        dct_search_result_clear(&seq[i].result);
        dct_search_result_clear(&par[i].result);
    }
}

int main(void)
{
    registry_should_name_every_method();
    run_should_reject_bad_definitions_without_evaluating();
    def_set_should_parse_check_and_format();
    methods_should_find_the_bowl_minimum();
    every_nlopt_algorithm_should_run_through_the_interface();
    methods_should_respect_the_limits();
    ipopt_should_use_the_surrogate_and_report_the_true_cost();
    ipopt_multistart_should_leave_the_basin_of_the_best_start_point();
    ipopt_should_skip_a_start_whose_stencil_fails();
    cache_should_never_evaluate_a_point_twice();
    failed_evaluations_should_be_penalised_counted_and_avoided();
    fixed_seed_should_repeat_the_evaluation_sequence();
    budget_and_wall_time_should_stop_every_method();
    gradient_should_match_the_analytic_bowl();
    concurrent_runs_should_match_sequential_runs();
    warm_start_should_leave_a_wrong_seed_for_the_global_well();
    return check_report("test_search");
}
