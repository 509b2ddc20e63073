// SPDX-License-Identifier: MIT
// A problem file's `effects` section (docs/effects.md "Effects in a problem file"):
//  - a problem with an effect simulates to the same trace, record and metrics, bit for bit,
//    as the problem without it and the same effect as a run option (--effect), for an
//    actuator effect, a drag effect and one with a companion setting (thermal_friction);
//  - the overlay rule: a run option's non-zero fields replace the problem's, the others stay;
//  - a problem with `effects: {}` runs as the problem without the key;
//  - the writer's round trip: the active effects printed with %.17g load back to the same bits;
//  - the merged set is checked like --effect (pressure_overshoot needs a lag).
// The refusals at load are cases of the bad-problem corpus (tests/bad_problems, test_problem).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/metrics.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/sim.h"

static char tmp_dir[64];

/// Writes problems/sedan_dct6.yaml with `tail` appended to tmp_dir/name; returns the path.
static const char *write_problem(const char *name, const char *tail)
{
    static char path[160];
    snprintf(path, sizeof path, "%s/%s", tmp_dir, name);
    FILE *in = fopen("problems/sedan_dct6.yaml", "rb");
    FILE *out = fopen(path, "wb");
    CHECK(in != NULL && out != NULL);
    if (!in || !out) {
        exit(2);
    }
    char buf[8192];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, in)) > 0) {
        fwrite(buf, 1, n, out);
    }
    fputs(tail, out);
    fclose(in);
    fclose(out);
    return path;
}

static dct_problem *load(const char *path)
{
    dct_problem *p = NULL;
    dct_problem_error err;
    dct_status st = dct_problem_load(path, &p, &err);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
    }
    CHECK(st == DCT_OK);
    return p;
}

/// One run at fast fidelity (the effects act the same at both fidelities; fast keeps it quick).
typedef struct run {
    dct_sim_result *r;
    dct_metrics m;
    dct_status st;
} run;

static run simulate(const dct_problem *p, const dct_effects *fx)
{
    run out = {0};
    char msg[256];
    dct_model *model = dct_model_create(p, msg, sizeof msg);
    CHECK(model != NULL);
    if (!model) {
        fprintf(stderr, "%s\n", msg);
        exit(2);
    }
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FAST;
    opt.record_trace = true;
    if (fx) {
        opt.effects = *fx;
    }
    out.r = dct_sim_result_create();
    out.st = dct_sim_run(model, &opt, out.r);
    memset(&out.m, 0, sizeof out.m);
    if (out.st == DCT_OK) {
        CHECK(dct_metrics_compute(model, out.r, &out.m) == DCT_OK);
    }
    dct_model_destroy(model);
    return out;
}

/// Trace-level equality: every value of every row bit for bit, the same metrics.
static bool same_run(const run *a, const run *b)
{
    if (a->st != DCT_OK || b->st != DCT_OK || !a->r->trace || !b->r->trace) {
        return false;
    }
    const dct_trace *x = a->r->trace, *y = b->r->trace;
    if (x->row_count != y->row_count || x->column_count != y->column_count || x->row_count < 100) {
        return false;
    }
    bool same = memcmp(x->values, y->values, x->row_count * x->column_count * sizeof(double)) == 0;
    same = same && memcmp(&a->m, &b->m, sizeof a->m) == 0;
    same = same && a->r->event_count == b->r->event_count;
    return same;
}

static bool traces_differ(const run *a, const run *b)
{
    const dct_trace *x = a->r->trace, *y = b->r->trace;
    return x->row_count != y->row_count ||
           memcmp(x->values, y->values, x->row_count * x->column_count * sizeof(double)) != 0;
}

static void free_run(run *r)
{
    dct_sim_result_destroy(r->r);
    r->r = NULL;
}

static dct_effects spec_effects(const char *spec1, const char *spec2)
{
    dct_effects fx = {0};
    char err[256];
    CHECK(dct_effects_apply_spec(spec1, &fx, NULL, err, sizeof err) == DCT_OK);
    if (spec2) {
        CHECK(dct_effects_apply_spec(spec2, &fx, NULL, err, sizeof err) == DCT_OK);
    }
    return fx;
}

/// (a) The section and the run option are one plant: same trace, for effects acting through
/// the actuator, the open clutch's drag and the pack's temperature.
static void problem_effect_equals_run_option(const dct_problem *plain)
{
    static const struct {
        const char *section, *spec;
    } cases[] = {
        {"effects:\n  hydraulic_lag: {tau_s: 0.0275, dead_time_s: 0.0085}\n",
         "hydraulic_lag:tau_s=0.0275,dead_time_s=0.0085"},
        {"effects:\n  clutch_drag:\n    torque_nm: 6.35\n", "clutch_drag:torque_nm=6.35"},
        {"effects:\n  thermal_friction: {dmu_per_k: -0.00085, capacity_j_per_k: 385}\n",
         "thermal_friction:dmu_per_k=-0.00085,capacity_j_per_k=385"},
    };
    run none = simulate(plain, NULL);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        dct_problem *p = load(write_problem("a.yaml", cases[i].section));
        if (!p) {
            continue;
        }
        dct_effects fx = spec_effects(cases[i].spec, NULL);
        CHECK(memcmp(&p->effects, &fx, sizeof fx) == 0);
        run from_file = simulate(p, NULL);
        run from_option = simulate(plain, &fx);
        CHECK(same_run(&from_file, &from_option));
        CHECK(traces_differ(&from_file, &none)); // the effect does act
        free_run(&from_file);
        free_run(&from_option);
        dct_problem_free(p);
    }
    free_run(&none);
}

/// (b) The overlay rule: the run's non-zero fields replace the problem's; the rest stay.
static void run_option_overrides_problem(const dct_problem *plain)
{
    dct_problem *p = load(write_problem("b.yaml", "effects:\n"
                                                  "  hydraulic_lag: {tau_s: 0.045, dead_time_s: 0.0215}\n"
                                                  "  clutch_drag: {torque_nm: 7.5}\n"));
    if (!p) {
        return;
    }
    dct_effects run_fx = spec_effects("hydraulic_lag:tau_s=0.0125,dead_time_s=0.0035", NULL);
    dct_effects expected = spec_effects("hydraulic_lag:tau_s=0.0125,dead_time_s=0.0035", "clutch_drag:torque_nm=7.5");
    dct_effects merged;
    char err[256];
    dct_model *m = dct_model_create(p, err, sizeof err);
    CHECK(m != NULL && dct_model_run_effects(m, &run_fx, &merged, err, sizeof err) == DCT_OK);
    CHECK(memcmp(&merged, &expected, sizeof merged) == 0);
    dct_model_destroy(m);
    run over = simulate(p, &run_fx);
    run ref = simulate(plain, &expected);
    CHECK(same_run(&over, &ref));
    free_run(&over);
    free_run(&ref);
    dct_problem_free(p);
}

/// (d) `effects: {}` is no effects: the same bits as the problem without the key.
static void empty_section_is_none(const dct_problem *plain)
{
    static const dct_effects zero = {0};
    CHECK(memcmp(&plain->effects, &zero, sizeof zero) == 0);
    dct_problem *p = load(write_problem("d.yaml", "effects: {}\n"));
    if (!p) {
        return;
    }
    CHECK(memcmp(&p->effects, &zero, sizeof zero) == 0);
    run a = simulate(plain, NULL), b = simulate(p, NULL);
    CHECK(same_run(&a, &b));
    free_run(&a);
    free_run(&b);
    dct_problem_free(p);
}

/// Appends the `effects` section of fx as the coordinator's writer prints it (effects.h).
static void print_section(const dct_effects *fx, char *out, size_t size)
{
    size_t o = (size_t)snprintf(out, size, "effects:\n");
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        if (!dct_effect_active(e, fx)) {
            continue;
        }
        o += (size_t)snprintf(out + o, size - o, "  %s:\n", e->name);
        for (unsigned k = 0; k < e->param_count; ++k) {
            o += (size_t)snprintf(out + o, size - o, "    %s: %.17g\n", e->params[k].key, dct_effect_get(e, k, fx));
        }
    }
}

/// The writer's round trip: values no decimal writes exactly, every effect of the library.
static void round_trip(void)
{
    static const char *const specs[][2] = {
        {"hydraulic_lag:tau_s=0.0123456789012345,dead_time_s=0.00987654321", "clutch_drag:torque_nm=3.14159265358979"},
        {"pressure_overshoot:fraction=0.1234567,tau_s=0.004", NULL}, // a lag below hydraulic_lag's range
        {"pressure_overshoot:fraction=0.2,tau_s=0.02", "hydraulic_lag:tau_s=0.02,dead_time_s=0.011"},
        {"thermal_friction:dmu_per_k=-0.0012345,capacity_j_per_k=777.7", "kiss_offset:bar=-0.3333333333333333"},
        {"oncoming_kiss_offset:bar=0.1111", "gear_backlash:factor=1.7"},
        {"firing_pulsation:amplitude_nm=33.3", "intervention_delay:s=0.0777"},
        {"damper_two_stage:knee_rad=0.0333,stiffness_ratio=2.22", NULL},
    };
    for (size_t i = 0; i < sizeof specs / sizeof specs[0]; ++i) {
        dct_effects fx = spec_effects(specs[i][0], specs[i][1]);
        char err[256] = "";
        CHECK(dct_effects_listable(&fx, err, sizeof err) == DCT_OK);
        char section[2048];
        print_section(&fx, section, sizeof section);
        dct_problem *p = load(write_problem("rt.yaml", section));
        if (p) {
            CHECK(memcmp(&p->effects, &fx, sizeof fx) == 0);
            dct_problem_free(p);
        }
    }
    // A lag the hydraulic_lag spec set after the overshoot's, outside the overshoot's range:
    // no section gives it back, and the writer is told so.
    dct_effects fx = spec_effects("pressure_overshoot:fraction=0.1,tau_s=0.01", "hydraulic_lag:tau_s=0.05");
    char err[256] = "";
    CHECK(dct_effects_listable(&fx, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "pressure_overshoot");
}

/// The merged set passes the checks of --effect: an overshoot without a lag is refused.
static void merged_set_is_checked(const dct_problem *plain)
{
    dct_effects fx = {0};
    fx.pressure_overshoot = 0.1; // by hand: --effect always sets the lag with it
    char err[256] = "";
    CHECK(dct_effects_check(&fx, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "effect pressure_overshoot: fraction=0.10000000000000001 needs tau_s in [0.003, 0.04] s");
    run r = simulate(plain, &fx);
    CHECK(r.st == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(r.r->message, "the run's effects: effect pressure_overshoot");
    free_run(&r);
    dct_effects out_of_range = {0};
    out_of_range.drag_torque_nm = 30.0;
    CHECK(dct_effects_check(&out_of_range, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "effect clutch_drag: torque_nm=30: expected a number in [0.5, 25] N m");
    // A problem's overshoot with a run's lag: the lag replaces the problem's, the overshoot stays.
    dct_problem *p = load(write_problem("m.yaml", "effects:\n  pressure_overshoot: {fraction: 0.15, tau_s: 0.01}\n"));
    if (p) {
        dct_model *m = dct_model_create(p, err, sizeof err);
        dct_effects run_fx = spec_effects("hydraulic_lag:tau_s=0.03,dead_time_s=0.005", NULL), merged;
        CHECK(m != NULL && dct_model_run_effects(m, &run_fx, &merged, err, sizeof err) == DCT_OK);
        CHECK(merged.pressure_overshoot == 0.15 && merged.hydraulic_lag_s == 0.03 &&
              merged.hydraulic_dead_time_s == 0.005);
        dct_model_destroy(m);
        dct_problem_free(p);
    }
}

int main(void)
{
    snprintf(tmp_dir, sizeof tmp_dir, "/tmp/dctcal_effects_XXXXXX");
    if (!mkdtemp(tmp_dir)) {
        perror("mkdtemp");
        return 2;
    }
    dct_problem *plain = load("problems/sedan_dct6.yaml");
    if (!plain) {
        return 1;
    }
    problem_effect_equals_run_option(plain);
    run_option_overrides_problem(plain);
    empty_section_is_none(plain);
    round_trip();
    merged_set_is_checked(plain);
    dct_problem_free(plain);
    static const char *const files[] = {"a.yaml", "b.yaml", "d.yaml", "rt.yaml", "m.yaml"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; ++i) {
        char path[160];
        snprintf(path, sizeof path, "%s/%s", tmp_dir, files[i]);
        remove(path);
    }
    rmdir(tmp_dir);
    return check_report("test_problem_effects");
}
