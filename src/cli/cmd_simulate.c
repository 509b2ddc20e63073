// SPDX-License-Identifier: MIT
/// dctcal simulate: one shift, its trace, metrics and picture.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"
#include "dctcal/fsutil.h"
#include "dctcal/metrics.h"
#include "dctcal/outputs.h"
#include "dctcal/plot.h"
#include "dctcal/sensor.h"
#include "dctcal/shift_plot.h"
#include "dctcal/trace.h"

const cli_option cli_simulate_options[] = {
    {"stage", true},        {"life-km", true},      {"life-engagements", true}, {"rise-rate", true},
    {"max-pressure", true}, {"fidelity", true},     {"friction", true},         {"regularisation", true},
    {"out", true},          {"sensor", false},      {"no-plot", false},         {"effect", true},
    {"quiet", false},       {"friction-law", true}, {"damping-scale", true},    {"shift-control", true},
    {NULL, false}};

const char cli_simulate_help[] =
    "usage: dctcal simulate PROBLEM.yaml [options]\n"
    "\n"
    "Simulates the problem's shift (or, without a shift, its end_time_s) and writes\n"
    "  DIR/trace.csv     time and every speed, clutch torque, pressure and clutch state\n"
    "  DIR/events.csv    every clutch mode change and shift-phase change\n"
    "  DIR/metrics.json  shift_time_s, hub_speed_std_rpm, stick_slip_count, friction_loss_J, ...\n"
    "  DIR/shift.png     speeds, clutch torques and pressures, shift phases marked (Fig. 13)\n"
    "  DIR/sensor.csv    with --sensor: the trace as a data recorder sees it\n"
    "\n"
    "options:\n"
    "  --stage NAME            friction life stage (early|metaphase|final; default: first)\n"
    "  --life-km KM            life position instead of a stage, 0..1e7 (friction interpolated)\n"
    "  --life-engagements N    life position in on-coming engagements (0..1e7 km worth)\n"
    "  --rise-rate BAR_PER_S   on-coming pressure rise rate, within shift.rise_rate_bar_per_s\n"
    "                          (default: problem nominal)\n"
    "  --max-pressure BAR      on-coming maximum pressure, within shift.max_pressure_bar\n"
    "                          (default: problem nominal)\n"
    "  --fidelity full|fast    full: mesh harmonics, TE, bearings (default full)\n"
    "  --shift-control paper|coordinated  shift control mode (default: problem shift.control)\n"
    "  --friction events|regularised  clutch friction model (default events)\n"
    "  --regularisation RADPS  slip scale of the regularised law, 1e-4..100 (default 0.5)\n"
    "  --friction-law linear|exponential  every lining's law: eq. (11) or eq. (10), same\n"
    "                          gradient at zero slip (default: the problem's law)\n"
    "  --damping-scale X       factor on every shaft, mesh and bearing damping coefficient,\n"
    "                          0.1..10 (default: the problem's solver.damping_scale, 1)\n"
    "  --effect NAME[:k=v,...] switch on an unmodelled effect (repeatable; docs/effects.md)\n"
    "                          (every other option at most once)\n"
    "  --out DIR               output folder (default out/simulate)\n"
    "  --sensor                also write sensor.csv (problem metrics.sensor_*)\n"
    "  --no-plot               skip shift.png\n"
    "  --quiet                 print nothing on success\n";

static dct_status write_events(const dct_model *m, const dct_sim_result *r, const char *path)
{
    static const char *clutch_modes[] = {"slip_backward", "free", "slip_forward", "locked"};
    static const char *phases[] = {"before", "fill", "torque", "inertia", "after", "microslip"}; // by code
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    fprintf(f.fp, "time_s,element,from,to,slip_rpm,torque_nm\n");
    for (size_t i = 0; i < r->event_count; ++i) {
        const dct_sim_event *e = &r->events[i];
        if (e->clutch >= 0) {
            fprintf(f.fp, "%.9f,%s,%s,%s,%.6g,%.6g\n", e->time_s, m->clutches[e->clutch].name,
                    clutch_modes[e->mode_before + 1], clutch_modes[e->mode_after + 1],
                    e->slip_radps * 30.0 / 3.14159265358979, e->torque_nm);
        } else {
            fprintf(f.fp, "%.9f,shift,%s,%s,,\n", e->time_s, phases[e->mode_before], phases[e->mode_after]);
        }
    }
    return dct_atomic_commit(&f);
}

/// The friction whose stages --stage names: the on-coming clutch's (the first clutch's without
/// a shift); -1 without one.
static int stage_friction(const dct_problem *p)
{
    int c = p->shift ? dct_problem_clutch_index(p, p->shift->on_coming_clutch) : -1;
    if (c < 0 && p->clutch_count > 0) c = 0;
    return c >= 0 ? dct_problem_friction_index(p, p->clutches[c].friction) : -1;
}

void cli_stage_names(const dct_problem *p, char *out, size_t size)
{
    out[0] = '\0';
    int f = stage_friction(p);
    if (f < 0 || p->friction_count == 0) {
        snprintf(out, size, "(none)");
        return;
    }
    for (unsigned s = 0, used = 0; s < p->frictions[f].stage_count && used < size; ++s) {
        int n = snprintf(out + used, size - used, "%s%s", s > 0 ? ", " : "", p->frictions[f].stages[s].name);
        used += n > 0 ? (unsigned)n : 0;
    }
}

bool cli_out_dir_ok(const char *command, const char *dir)
{
    char why[512];
    if (dct_outputs_check_dir(dir, why, sizeof why)) return true;
    cli_error("dctcal %s: %s\n", command, why);
    return false;
}

bool cli_options_fit_problem(const char *command, const char *path, const dct_problem *p, const char *stage,
                             double rise_rate_bar_per_s, double max_pressure_bar)
{
    if (stage && !dct_problem_has_stage(p, stage)) {
        char names[512];
        cli_stage_names(p, names, sizeof names);
        cli_error("dctcal %s: --stage '%s': no such life stage in %s: expected one of %s\n", command, cli_shown(stage),
                  cli_shown(path), names);
        return false;
    }
    if (!p->shift) {
        if (!isnan(rise_rate_bar_per_s) || !isnan(max_pressure_bar)) {
            cli_error("dctcal %s: --%s: %s has no shift section: expected no shift options\n", command,
                      isnan(rise_rate_bar_per_s) ? "max-pressure" : "rise-rate", cli_shown(path));
            return false;
        }
        return true;
    }
    const dct_control_range *rise = &p->shift->rise_rate_bar_per_s, *peak = &p->shift->max_pressure_bar;
    if (!isnan(rise_rate_bar_per_s) && !(rise_rate_bar_per_s >= rise->min && rise_rate_bar_per_s <= rise->max)) {
        cli_error("dctcal %s: --rise-rate: rise rate %g bar/s is outside the problem's range [%g, %g] "
                  "(shift.rise_rate_bar_per_s)\n",
                  command, rise_rate_bar_per_s, rise->min, rise->max);
        return false;
    }
    if (!isnan(max_pressure_bar) && !(max_pressure_bar >= peak->min && max_pressure_bar <= peak->max)) {
        cli_error("dctcal %s: --max-pressure: max pressure %g bar is outside the problem's range [%g, %g] "
                  "(shift.max_pressure_bar)\n",
                  command, max_pressure_bar, peak->min, peak->max);
        return false;
    }
    return true;
}

/// A failed run: its message (which names the file already when the file is at fault)
/// and the exit code: 3 when a value of the problem file made it fail, else 1.
static int report_run_failure(const char *path, const dct_sim_result *r, dct_status st)
{
    const char *msg = r ? r->message : "out of memory";
    bool names_file = strncmp(msg, path, strlen(path)) == 0;
    cli_error("dctcal simulate: %s%s%s (%s)\n", names_file ? "" : path, names_file ? "" : ": ", msg,
              dct_status_name(st));
    bool file_at_fault = st == DCT_ERR_VALUE || st == DCT_ERR_REFERENCE || st == DCT_ERR_PARSE;
    return file_at_fault ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
}

/// Why the last write failed: errno as the writers keep it (ENOSPC on a full disk, EFBIG past
/// `ulimit -f`), or a plain word when they set none.
static const char *write_failure(void)
{
    return errno ? strerror(errno) : "write failed";
}

/// Every result file, into the staging folder; prints what failed. Returns an exit code.
static int write_outputs(const cli_args *a, const dct_outputs *outs, const dct_problem *problem, const dct_model *model,
                         const dct_run_options *opt, const dct_sim_result *r, const dct_metrics *met, char *err,
                         size_t err_size)
{
    char path[4096];
    const char *out = outs->dir;
    const char *fid = opt->fidelity == DCT_FIDELITY_FULL ? "full" : "fast";
    int f = stage_friction(problem); // the stage the run used: that friction's first
    const char *first_stage =
        f >= 0 && problem->frictions[f].stage_count > 0 ? problem->frictions[f].stages[0].name : "none";
    const char *stage = opt->stage ? opt->stage : (isnan(opt->life_km) ? first_stage : "life");
    errno = 0;
    if (dct_trace_write_csv(r->trace, dct_outputs_path(outs, "trace.csv", path, sizeof path)) != DCT_OK) {
        cli_error("dctcal simulate: cannot write '%s/trace.csv': %s\n", cli_path_shown(out), write_failure());
        return DCT_EXIT_FAILURE;
    }
    if (write_events(model, r, dct_outputs_path(outs, "events.csv", path, sizeof path)) != DCT_OK) {
        cli_error("dctcal simulate: cannot write '%s/events.csv': %s\n", cli_path_shown(out), write_failure());
        return DCT_EXIT_FAILURE;
    }
    if (met && dct_metrics_write_json(met, r, problem->name, stage, fid,
                                      dct_outputs_path(outs, "metrics.json", path, sizeof path)) != DCT_OK) {
        cli_error("dctcal simulate: cannot write '%s/metrics.json': %s\n", cli_path_shown(out), write_failure());
        return DCT_EXIT_FAILURE;
    }
    if (cli_flag(a, "sensor")) {
        dct_trace *sensor = NULL;
        bool ok = dct_sensor_view(r->trace, problem->metrics.sensor_sample_hz, problem->metrics.sensor_cutoff_hz,
                                  &sensor) == DCT_OK &&
                  dct_trace_write_csv(sensor, dct_outputs_path(outs, "sensor.csv", path, sizeof path)) == DCT_OK;
        dct_trace_destroy(sensor);
        if (!ok) {
            cli_error("dctcal simulate: cannot make the sensor view '%s/sensor.csv'\n", cli_path_shown(out));
            return DCT_EXIT_FAILURE;
        }
    }
    if (!cli_flag(a, "no-plot")) {
        char title[512];
        snprintf(title, sizeof title, "%s, stage %s, %.3g bar/s, %.3g bar, %s fidelity", problem->name, stage,
                 r->rise_rate_bar_per_s, r->max_pressure_bar, fid);
        if (isnan(r->rise_rate_bar_per_s)) {
            snprintf(title, sizeof title, "%s", problem->name);
        }
        if (dct_plot_shift(model, r->trace, r, outs->stage, "shift.png", title, err, err_size) != DCT_OK) {
            cli_error("dctcal simulate: %s/shift.png: %s\n", cli_path_shown(out), err);
            return DCT_EXIT_FAILURE;
        }
    }
    return DCT_EXIT_OK;
}

int cmd_simulate(const cli_args *a)
{
    dct_status commit_st = DCT_OK;
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem_control(a, a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) {
        return rc;
    }
    dct_run_options opt;
    if (!cli_run_options(a, problem, &opt) || !cli_effects(a, &opt.effects, NULL) ||
        !cli_options_fit_problem("simulate", a->positional[0], problem, opt.stage, opt.rise_rate_bar_per_s,
                                 opt.max_pressure_bar)) {
        dct_model_destroy(model);
        dct_problem_free(problem);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(a, "out");
    if (!out) {
        out = "out/simulate";
    }
    bool quiet = cli_flag(a, "quiet");
    char err[512];
    if (!cli_out_dir_ok("simulate", out)) {
        dct_model_destroy(model);
        dct_problem_free(problem);
        return DCT_EXIT_USAGE;
    }
    dct_outputs outs;
    if (dct_outputs_begin(&outs, out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal simulate: %s\n", err);
        dct_model_destroy(model);
        dct_problem_free(problem);
        return DCT_EXIT_FAILURE;
    }
    dct_sim_result *r = dct_sim_result_create();
    dct_status st = r ? dct_sim_run(model, &opt, r) : DCT_ERR_NOMEM;
    // A shift that started always has metrics (a non-synchronised one says so in them).
    dct_metrics met;
    bool have_metrics = st == DCT_OK && problem->shift && dct_metrics_compute(model, r, &met) == DCT_OK;
    if (st == DCT_OK && problem->shift && !have_metrics) {
        snprintf(r->message, sizeof r->message, "the metrics of the shift could not be computed");
        st = DCT_ERR_SOLVER;
    }
    if (st != DCT_OK) {
        rc = report_run_failure(a->positional[0], r, st);
        dct_outputs_abort(&outs);
        dct_sim_result_destroy(r);
        dct_model_destroy(model);
        dct_problem_free(problem);
        return rc;
    }
    rc = write_outputs(a, &outs, problem, model, &opt, r, have_metrics ? &met : NULL, err, sizeof err);
    if (rc == DCT_EXIT_OK && (commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
        cli_error("dctcal simulate: %s\n", err);
        rc = cli_commit_exit(commit_st);
    }
    dct_outputs_abort(&outs);
    const char *fid = opt.fidelity == DCT_FIDELITY_FULL ? "full" : "fast";
    if (rc == DCT_EXIT_OK && !quiet) {
        cli_say("%s: %s fidelity, %ld steps, %ld RHS evaluations, %ld clutch events, %.3f s wall\n", problem->name, fid,
                r->steps, r->rhs_evals, r->root_events, r->wall_time_s);
        if (!problem->shift) {
            cli_say("no shift section: trace and events only, no metrics.json\n");
        }
        if (have_metrics) {
            cli_say("shift time %.4f s, hub speed std %.2f rpm, stick-slip %u (raw %u), friction loss %.1f J, end slip "
                    "%.2f rpm\n",
                    met.shift_time_s, met.hub_speed_std_rpm, met.stick_slip_count, met.raw_lock_to_slip,
                    met.friction_loss_j, met.end_slip_rpm);
        }
        if (r->message[0]) {
            cli_say("warning: %s\n", r->message);
        }
        cli_say("wrote %s/\n", cli_path_shown(out));
    }
    dct_sim_result_destroy(r);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}
