// SPDX-License-Identifier: MIT
/// A vehicle's own shift controller identified from its logged commands and engine torque
/// (docs/controller-id.md):
///  (a) shifts that dctcal's `paper` controller made with known, non-default keys (no off-going
///      step, a release delay, a fill pulse shorter than the fill, an open-loop torque reduction):
///      every key comes back within what the recorder's sampling resolves;
///  (b) shifts of the closed-loop `coordinated` controller: not open loop, with a reason;
///  (c) every dev1 case of the independent plant: its commands rebuilt within one sample's ramp
///      travel, the torque within its logging step;
///  (d) a simulation of the problem with a dev1 case's controller applied commands what that
///      case's shift logged, at its rise rate and max pressure.
/// `test_controller_id --table FILE` writes the dev1 table (results/controller_id_dev1.md).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dctcal/controller_id.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/problem_edit.h"
#include "dctcal/sim.h"
#include "dctcal/synth.h"
#include "dctcal/trace.h"

static const char *const problem_path = "problems/sedan_dct6.yaml";
static const char *const dev1_dir = "../shared/validation/independent-plant/dev1";
static char dir[256];

/// The sedan with `edits` (pairs: text, replacement) applied, written to dir/name.yaml.
static void write_problem(const char *name, const char *const *edits, size_t n_edits, char *path, size_t size)
{
    FILE *fp = fopen(problem_path, "rb");
    static char text[1 << 16], out[1 << 16];
    size_t len = fp ? fread(text, 1, sizeof text - 1, fp) : 0;
    if (fp) fclose(fp);
    text[len] = '\0';
    for (size_t k = 0; k + 1 < 2 * n_edits; k += 2) {
        char *at = strstr(text, edits[k]);
        CHECK(at != NULL);
        if (!at) continue;
        size_t head = (size_t)(at - text);
        snprintf(out, sizeof out, "%.*s%s%s", (int)head, text, edits[k + 1], at + strlen(edits[k]));
        memcpy(text, out, strlen(out) + 1);
    }
    snprintf(path, size, "%s/%s.yaml", dir, name);
    fp = fopen(path, "wb");
    if (fp) {
        fputs(text, fp);
        fclose(fp);
    }
}

/// Three synthetic shifts of problem `path` at rise rates 12, 22, 32 bar/s and max pressures
/// 4.5, 5.0, 6.5 bar, made by `control`, at 1 kHz with 3 rpm noise (the dev1 recorder's).
static void make_shifts(const char *path, const char *name, dct_shift_control control, dct_measured **shifts)
{
    const double rise[3] = {12.0, 22.0, 32.0}, pmax[3] = {4.5, 5.0, 6.5};
    for (unsigned j = 0; j < 3; ++j) {
        dct_synth_def sd = dct_synth_def_default();
        sd.rise_rate_bar_per_s = rise[j];
        sd.max_pressure_bar = pmax[j];
        sd.stage = "metaphase";
        sd.noise_rpm = 3.0;
        sd.sample_hz = 1000.0;
        sd.seed = 40 + j;
        sd.fidelity = DCT_FIDELITY_FAST;
        sd.control = control;
        char prefix[400], csv[420], err[512];
        snprintf(prefix, sizeof prefix, "%s/%s%u", dir, name, j);
        dct_status st = dct_synth_write(path, &sd, prefix, err, sizeof err);
        if (st != DCT_OK) fprintf(stderr, "synth: %s\n", err);
        CHECK(st == DCT_OK);
        snprintf(csv, sizeof csv, "%s.csv", prefix);
        shifts[j] = NULL;
        CHECK(dct_measured_load(csv, &shifts[j], err, sizeof err) == DCT_OK);
    }
}

static dct_model *load_model(const char *path, dct_problem **problem)
{
    dct_problem_error perr;
    if (dct_problem_load(path, problem, &perr) != DCT_OK) {
        fprintf(stderr, "%s\n", perr.message);
        return NULL;
    }
    return dct_model_create(*problem, NULL, 0);
}

typedef struct key_sink {
    dct_problem_doc *doc;
    unsigned calls;
    bool ok;
} key_sink;

static void key_to_doc(void *ctx, const char *path, double number, const char *word)
{
    key_sink *k = ctx;
    char err[512] = "";
    ++k->calls;
    if (!k->doc) return;
    dct_status st = word ? dct_problem_doc_set_word(k->doc, path, word, err, sizeof err)
                         : dct_problem_doc_set_number(k->doc, path, number, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "%s: %s\n", path, err);
    k->ok = k->ok && st == DCT_OK;
}

/// The sedan with the identified controller's keys (dct_controller_id_keys, the list recalibrate
/// writes) in a file of its own, loaded: the keys must be ones the loader takes.
static dct_model *model_with_controller(const dct_controller_id *id, const char *name, dct_problem **problem)
{
    char err[512] = "", path[400];
    key_sink k = {NULL, 0, true};
    CHECK(dct_problem_doc_read(problem_path, &k.doc, err, sizeof err) == DCT_OK);
    if (!k.doc) return NULL;
    // the label map is named beside problems/; this file is elsewhere and writes no table
    CHECK(dct_problem_doc_remove(k.doc, "calibration.label_map", err, sizeof err) == DCT_OK);
    CHECK(dct_controller_id_keys(id, true, dct_problem_doc_has(k.doc, "engine.intervention"), key_to_doc, &k) ==
          DCT_OK);
    snprintf(path, sizeof path, "%s/%s.yaml", dir, name);
    CHECK(k.ok && dct_problem_doc_write(k.doc, path, NULL, err, sizeof err) == DCT_OK);
    dct_problem_doc_free(k.doc);
    return load_model(path, problem);
}

/// (a) known keys, recovered. Bounds: a time read from a ramp's line is delayed by the recorder's
/// anti-alias filter (2nd-order Butterworth at f_c: group delay sqrt(2) / (2 pi f_c)) and seen on
/// the sample grid (one period); the pulse is the time between two edges the filter delays alike,
/// so one period; the engine torque is held at a 10 ms bus rate, so the reduction's start and its
/// restore time within one bus period; a rate from a noise-free ramp of hundreds of samples, and
/// every level, within the recorder's printed digits (1e-4 relative).
static void test_synthetic_paper(void)
{
    const char *edits[] = {
        "  intervention:\n    enabled: true",
        "  torque_reduction:\n    fraction: 0.27\n    delay_s: 0.013\n    restore_time_s: 0.04\n"
        "  intervention:\n    enabled: false",
        "  holding_pressure_bar: 8.0\n",
        "  holding_pressure_bar: 3.1\n  off_going_step: false\n  off_going_release_delay_s: 0.012\n"
        "  fill_pulse_time_s: 0.055\n",
        "  off_going_release_rate_bar_per_s: 20\n",
        "  off_going_release_rate_bar_per_s: 17.5\n",
        "  fill_pressure_bar: 4.0\n",
        "  fill_pressure_bar: 3.6\n",
        "  fill_time_s: 0.08\n",
        "  fill_time_s: 0.085\n",
    };
    char path[400];
    write_problem("vehicle", edits, sizeof edits / sizeof *edits / 2, path, sizeof path);
    dct_problem *problem = NULL;
    dct_model *model = load_model(path, &problem);
    CHECK(model != NULL);
    if (!model) return;
    dct_measured *shifts[3];
    make_shifts(path, "paper", DCT_SHIFT_CONTROL_PAPER, shifts);
    dct_controller_id *id = calloc(1, sizeof *id);
    char err[512] = "";
    CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
    if (!id->open_loop) fprintf(stderr, "paper synth: not open loop: %s\n", id->reason);
    CHECK(id->open_loop);
    const double dt = 1e-3, bus = 0.01;
    double f_c = fmin(problem->metrics.sensor_cutoff_hz, 0.3 * 1000.0); // as dct_synth_write's recorder
    const double ramp_time = dt + sqrt(2.0) / (2.0 * M_PI * f_c);
    CHECK_NEAR(id->holding_pressure_bar.value, 3.1, 1e-4 * 3.1);
    CHECK(!id->off_going_step);
    CHECK_NEAR(id->release_delay_s.value, 0.012, ramp_time);
    CHECK_NEAR(id->release_rate_bar_per_s.value, 17.5, 1e-4 * 17.5);
    CHECK_NEAR(id->fill_pressure_bar.value, 3.6, 1e-4 * 3.6);
    CHECK_NEAR(id->fill_pulse_time_s.value, 0.055, dt);
    CHECK_NEAR(id->fill_time_s.value, 0.085, ramp_time);
    CHECK(id->torque_identified);
    CHECK_NEAR(id->torque_delay_s.value, 0.013, bus);
    CHECK_NEAR(id->torque_restore_time_s.value, 0.04, bus);
    // The share: the map is read at an engine speed with 3 rpm noise; its slope there is
    // below 0.1 N m/rpm (docs/model.md's map), so 0.3 N m of ~130 N m: 0.3 %; plus the bus
    // hold's mistiming, which the fit spreads over the reduced stretch: 1 % in all.
    CHECK_NEAR(id->torque_fraction.value, 0.27, 0.01);
    for (size_t k = 0; k < 3; ++k) {
        CHECK(id->shifts[k].rms_off_bar <= id->shifts[k].bound_off_bar);
        CHECK(id->shifts[k].rms_on_bar <= id->shifts[k].bound_on_bar);
        CHECK(id->shifts[k].rms_torque_nm <= id->shifts[k].bound_torque_nm);
    }
    printf("paper synth: hold %.5g rate %.5g delay %.4g pulse %.4g fill %.4g | f %.4g d %.4g r %.4g | rms %.3g %.3g "
           "%.3g\n",
           id->holding_pressure_bar.value, id->release_rate_bar_per_s.value, id->release_delay_s.value,
           id->fill_pulse_time_s.value, id->fill_time_s.value, id->torque_fraction.value, id->torque_delay_s.value,
           id->torque_restore_time_s.value, id->rms_off_bar, id->rms_on_bar, id->rms_torque_nm);
    for (int j = 0; j < 3; ++j) dct_measured_free(shifts[j]);
    free(id);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

/// (b) the closed-loop coordinated controller is not taken for an open-loop one.
static void test_synthetic_coordinated(void)
{
    dct_problem *problem = NULL;
    dct_model *model = load_model(problem_path, &problem);
    CHECK(model != NULL);
    if (!model) return;
    dct_measured *shifts[3];
    make_shifts(problem_path, "coord", DCT_SHIFT_CONTROL_COORDINATED, shifts);
    dct_controller_id *id = calloc(1, sizeof *id);
    char err[512] = "";
    CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
    CHECK(!id->open_loop);
    CHECK(id->reason[0] != '\0');
    printf("coordinated synth: open_loop %d: %s\n", id->open_loop, id->reason);
    key_sink none = {NULL, 0, true};
    CHECK(dct_controller_id_keys(id, true, true, key_to_doc, &none) == DCT_ERR_VALUE && none.calls == 0);
    for (int j = 0; j < 3; ++j) dct_measured_free(shifts[j]);
    free(id);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

/// The paper controller's defaults (a step to the margin pressure, the release at the end of the
/// fill): the step is seen, its release delay is the fill time (bounds as in (a)).
static void test_synthetic_step(void)
{
    const char *edits[] = {"  intervention:\n    enabled: true", "  intervention:\n    enabled: false"};
    char path[400];
    write_problem("stepping", edits, 1, path, sizeof path);
    dct_problem *problem = NULL;
    dct_model *model = load_model(path, &problem);
    CHECK(model != NULL);
    if (!model) return;
    dct_measured *shifts[3];
    make_shifts(path, "step", DCT_SHIFT_CONTROL_PAPER, shifts);
    dct_controller_id *id = calloc(1, sizeof *id);
    char err[512] = "";
    CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
    if (!id->open_loop) fprintf(stderr, "step synth: not open loop: %s\n", id->reason);
    CHECK(id->open_loop);
    CHECK(id->off_going_step);
    CHECK(id->step_pressure_bar.value < id->holding_pressure_bar.value);
    double f_c = fmin(problem->metrics.sensor_cutoff_hz, 0.3 * 1000.0);
    const double ramp_time = 1e-3 + sqrt(2.0) / (2.0 * M_PI * f_c);
    CHECK_NEAR(id->holding_pressure_bar.value, problem->shift->holding_pressure_bar, 1e-4 * 8.0);
    CHECK_NEAR(id->release_delay_s.value, problem->shift->fill_time_s, ramp_time);
    CHECK_NEAR(id->release_rate_bar_per_s.value, problem->shift->off_going_release_rate_bar_per_s, 1e-4 * 20.0);
    CHECK_NEAR(id->fill_pulse_time_s.value, problem->shift->fill_time_s, 1e-3);
    // The intervention is off: the engine gives its map torque, nothing to identify.
    CHECK(!id->torque_identified);
    printf("step synth: hold %.5g step %.5g delay %.4g rate %.5g | torque: %s\n", id->holding_pressure_bar.value,
           id->step_pressure_bar.value, id->release_delay_s.value, id->release_rate_bar_per_s.value, id->torque_reason);
    for (int j = 0; j < 3; ++j) dct_measured_free(shifts[j]);
    free(id);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

static bool load_case(int c, dct_measured **shifts)
{
    for (int j = 0; j < 3; ++j) {
        char path[512], err[512];
        snprintf(path, sizeof path, "%s/d%02d/shift%d.csv", dev1_dir, c, j + 1);
        shifts[j] = NULL;
        if (dct_measured_load(path, &shifts[j], err, sizeof err) != DCT_OK) {
            fprintf(stderr, "%s\n", err);
            return false;
        }
    }
    return true;
}

static void table_row(FILE *fp, int c, const dct_controller_id *id)
{
    fprintf(fp,
            "| d%02d | %s | %.5g | %s | %.4g | %.5g | %.4g | %.4g | %.4g | %.4g | %.4g (%.2g) | %.4g (%.2g) | %.4g | "
            "%.3g / %.3g | %.3g / %.3g | %.3g / %.3g |\n",
            c, id->open_loop ? "yes" : "no", id->holding_pressure_bar.value, id->off_going_step ? "yes" : "none",
            id->release_delay_s.value, id->release_rate_bar_per_s.value, id->fill_pressure_bar.value,
            id->fill_pulse_time_s.value, id->fill_time_s.value, id->kiss_command_bar.value, id->torque_fraction.value,
            id->torque_fraction.spread, id->torque_delay_s.value, id->torque_delay_s.spread,
            id->torque_restore_time_s.value, id->rms_off_bar, id->shifts[0].bound_off_bar, id->rms_on_bar,
            id->shifts[0].bound_on_bar, id->rms_torque_nm, id->shifts[0].bound_torque_nm);
}

/// (c) every dev1 case; with table, its row.
static void test_dev1(FILE *table)
{
    dct_problem *problem = NULL;
    dct_model *model = load_model(problem_path, &problem);
    CHECK(model != NULL);
    if (!model) return;
    dct_controller_id *id = calloc(1, sizeof *id);
    for (int c = 1; c <= 18; ++c) {
        dct_measured *shifts[3];
        if (!load_case(c, shifts)) {
            CHECK(false);
            continue;
        }
        char err[512] = "";
        CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
        if (!id->open_loop) fprintf(stderr, "d%02d: %s\n", c, id->reason);
        CHECK(id->open_loop);
        CHECK(id->torque_identified);
        for (size_t k = 0; k < 3; ++k) {
            const dct_controller_shift_id *o = &id->shifts[k];
            // Well below the fill pulse height: the open-loop bounds are a sample's ramp travel.
            CHECK(o->rms_off_bar <= o->bound_off_bar);
            CHECK(o->rms_on_bar <= o->bound_on_bar);
            CHECK(o->bound_on_bar < 0.1 * (id->fill_pressure_bar.value - id->model_kiss_bar));
            CHECK(o->rms_torque_nm <= o->bound_torque_nm);
        }
        if (table) table_row(table, c, id);
        if (c == 1 && !table) {
            // Without the engine torque column the reduction is not identified, and it says so.
            free(shifts[1]->engine_torque_nm);
            shifts[1]->engine_torque_nm = NULL;
            CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
            CHECK(id->open_loop);
            CHECK(!id->torque_identified);
            CHECK_STR_CONTAINS(id->torque_reason, "no engine_torque_Nm column");
        }
        for (int j = 0; j < 3; ++j) dct_measured_free(shifts[j]);
    }
    free(id);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

/// Trace column `name` at time t (linear between the rows around t; rows are time-ordered).
static double trace_at_time(const dct_trace *tr, int col_t, int col, double t)
{
    size_t lo = 0, hi = tr->row_count - 1;
    if (t <= dct_trace_at(tr, 0, (size_t)col_t)) return dct_trace_at(tr, 0, (size_t)col);
    if (t >= dct_trace_at(tr, hi, (size_t)col_t)) return dct_trace_at(tr, hi, (size_t)col);
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (dct_trace_at(tr, mid, (size_t)col_t) <= t)
            lo = mid;
        else
            hi = mid;
    }
    double t0 = dct_trace_at(tr, lo, (size_t)col_t), t1 = dct_trace_at(tr, hi, (size_t)col_t);
    double v0 = dct_trace_at(tr, lo, (size_t)col), v1 = dct_trace_at(tr, hi, (size_t)col);
    return t1 > t0 ? v0 + (v1 - v0) * (t - t0) / (t1 - t0) : v1;
}

/// (d) every dev1 case's controller applied to the problem and simulated at one of its shifts'
/// rise rate and max pressure (the three operating points in turn over the cases): the trace's
/// commands, aligned at the command, are the logged ones within the open-loop bounds of (c)
/// (one sample's ramp travel, one mis-timed sample at each of the pulse's edges).
static void test_simulate_applied(void)
{
    for (int c = 1; c <= 18; ++c) {
        dct_problem *problem = NULL;
        dct_model *model = load_model(problem_path, &problem);
        CHECK(model != NULL);
        if (!model) return;
        dct_measured *shifts[3];
        if (!load_case(c, shifts)) {
            CHECK(false);
            continue;
        }
        dct_controller_id *id = calloc(1, sizeof *id);
        char err[512] = "";
        CHECK(dct_controller_identify(model, shifts, 3, id, err, sizeof err) == DCT_OK);
        dct_model_destroy(model);
        dct_problem_free(problem);
        char name[16];
        snprintf(name, sizeof name, "applied_d%02d", c);
        model = model_with_controller(id, name, &problem);
        CHECK(model != NULL);
        if (model) {
            CHECK(problem->shift->control == DCT_SHIFT_CONTROL_PAPER &&
                  problem->engine->torque_reduction.enabled == id->torque_identified);
        }
        int j = (c - 1) % 3;
        const dct_measured *ms = shifts[j];
        dct_run_options opt = dct_run_options_default();
        opt.stage = ms->stage;
        opt.rise_rate_bar_per_s = ms->rise_rate_bar_per_s;
        opt.max_pressure_bar = ms->max_pressure_bar;
        opt.fidelity = DCT_FIDELITY_FAST;
        dct_sim_result *r = dct_sim_result_create();
        dct_status st = model ? dct_sim_run(model, &opt, r) : DCT_ERR_VALUE;
        if (st != DCT_OK) fprintf(stderr, "d%02d: %s\n", c, r->message);
        CHECK(st == DCT_OK);
        if (st == DCT_OK) {
            const dct_trace *tr = r->trace;
            int ct = dct_trace_column(tr, "time_s"), co = dct_trace_column(tr, "odd_pressure_cmd_bar"),
                ce = dct_trace_column(tr, "even_pressure_cmd_bar");
            double t_end = dct_trace_at(tr, tr->row_count - 1, (size_t)ct) - r->t_command_s;
            double e_off = 0, e_on = 0;
            size_t n = 0;
            for (size_t i = 0; i < ms->sample_count; ++i) {
                double tau = ms->time_s[i] - ms->shift_command_s;
                if (tau < -0.05 || tau > t_end) continue;
                double off = trace_at_time(tr, ct, co, r->t_command_s + tau);
                double on = trace_at_time(tr, ct, ce, r->t_command_s + tau);
                e_off += (off - ms->odd_pressure_cmd_bar[i]) * (off - ms->odd_pressure_cmd_bar[i]);
                e_on += (on - ms->even_pressure_cmd_bar[i]) * (on - ms->even_pressure_cmd_bar[i]);
                ++n;
            }
            double rms_off = sqrt(e_off / (double)n), rms_on = sqrt(e_on / (double)n);
            double dt = 1.0 / ms->sample_rate_hz;
            double b_off = id->release_rate_bar_per_s.value * dt + 1e-4 * id->holding_pressure_bar.value;
            double b_on = ms->rise_rate_bar_per_s * dt +
                          2.0 * fabs(id->fill_pressure_bar.value - id->model_kiss_bar) / sqrt((double)n) +
                          1e-4 * ms->max_pressure_bar;
            printf("d%02d shift%d simulated: commands RMS off %.3g bar (bound %.3g), on %.3g bar (bound %.3g)\n", c,
                   j + 1, rms_off, b_off, rms_on, b_on);
            CHECK(rms_off <= b_off);
            CHECK(rms_on <= b_on);
        }
        dct_sim_result_destroy(r);
        for (int k = 0; k < 3; ++k) dct_measured_free(shifts[k]);
        free(id);
        dct_model_destroy(model);
        dct_problem_free(problem);
    }
}

int main(int argc, char **argv)
{
    FILE *table = NULL;
    if (argc == 3 && strcmp(argv[1], "--table") == 0) {
        table = fopen(argv[2], "w");
        if (!table) return 2;
        fprintf(table, "# The shift controller of the dev1 vehicles, identified from their logs\n\n"
                       "Made by `build/tests/test_controller_id --table results/controller_id_dev1.md` (from the "
                       "repo root; docs/controller-id.md): per case, the three shifts' controller (medians; a "
                       "spread is max - min over the shifts), and the largest RMS over the shifts of the commands "
                       "and engine torque rebuilt with those values against the logged ones, from the command on, "
                       "with the bound each must meet (one sample's ramp travel; that plus one mis-timed sample of "
                       "the fill pulse's edge; the logged torque's RMS change from one bus value to the next). "
                       "The torque's restore starts at each shift's own synchronisation.\n\n");
        fprintf(table, "| case | open loop | holding bar | step | release delay s | release rate bar/s | fill bar | "
                       "pulse s | fill s | kiss cmd bar | torque fraction (spread) | torque delay s (spread) | "
                       "restore s | RMS off / bound bar | RMS on / bound bar | RMS torque / bound N m |\n");
        fprintf(table, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        test_dev1(table);
        fclose(table);
        return check_report("test_controller_id --table");
    }
    snprintf(dir, sizeof dir, "/tmp/dctcal_ctlid_XXXXXX");
    if (!mkdtemp(dir)) return 2;
    test_dev1(NULL);
    test_synthetic_paper();
    test_synthetic_coordinated();
    test_synthetic_step();
    test_simulate_applied();
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return check_report("test_controller_id");
}
