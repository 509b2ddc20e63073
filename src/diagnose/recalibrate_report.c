// SPDX-License-Identifier: MIT
/// recalibration.md and recalibration.json (dctcal/recalibrate.h, docs/recalibrate.md): what the
/// calibrator reads to decide whether to flash the vehicle's entry.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "base/num_text.h"
#include "dctcal/fsutil.h"
#include "dctcal/plot.h"
#include "dctcal/recalibrate.h"
#include "diagnose/json_file.h"
#include "diagnose/nuisance.h"

static json_t *eval_json(const dct_eval *e, int *ok)
{
    json_t *o = json_object();
    *ok &= dct_json_set(o, "status", dct_json_text(e->status == DCT_OK ? "ok" : dct_status_name(e->status)));
    *ok &= dct_json_set(o, "cost", dct_json_real(e->cost, 10));
    *ok &= dct_json_set(o, "feasible", json_boolean(e->feasible));
    *ok &= dct_json_set(o, "hub_speed_std_rpm", dct_json_real(e->hub_speed_std_rpm, 8));
    *ok &= dct_json_set(o, "stick_slip_count", json_integer((json_int_t)e->stick_slip_count));
    *ok &= dct_json_set(o, "friction_loss_J", dct_json_real(e->friction_loss_j, 8));
    *ok &= dct_json_set(o, "shift_time_s", dct_json_real(e->shift_time_s, 8));
    return o;
}

static json_t *entry_json(const dct_recal_entry *e, int *ok)
{
    json_t *o = json_object();
    *ok &= dct_json_set(o, "rise_rate_bar_per_s", dct_json_real(e->x[0], 10));
    *ok &= dct_json_set(o, "max_pressure_bar", dct_json_real(e->x[1], 10));
    *ok &= dct_json_set(o, "on_vehicle", eval_json(&e->on_vehicle, ok));
    *ok &= dct_json_set(o, "on_nominal", eval_json(&e->on_nominal, ok));
    return o;
}

static dct_status write_json(const dct_recal_vehicle *v, const dct_recal_entry *nom, const dct_recal_entry *rec,
                             const char *path)
{
    int ok = 1;
    json_t *root = json_object();
    const dct_identify_report *id = v->identify;
    const dct_diag_report *dg = v->diagnosis;
    ok &= dct_json_set(root, "life_km", dct_json_real(v->life_km, 10));
    ok &= dct_json_set(root, "life_low_km", dct_json_real(id->life_low_km, 10));
    ok &= dct_json_set(root, "life_high_km", dct_json_real(id->life_high_km, 10));
    ok &= dct_json_set(root, "stage", dct_json_text(id->stage));
    ok &= dct_json_set(root, "input_torque_nm", dct_json_real(v->input_torque_nm, 8));
    ok &= dct_json_set(root, "entry_torque_nm", dct_json_real(v->entry_torque_nm, 8));
    ok &= dct_json_set(root, "throttle", dct_json_real(v->throttle, 8));
    ok &= dct_json_set(root, "effect", dct_json_text(dg->effect));
    ok &= dct_json_set(root, "effect_confidence", dct_json_real(dg->confidence, 4));
    json_t *params = json_object();
    const dct_effect_info *e = dct_effect_find(dg->effect);
    for (unsigned k = 0; e && k < e->param_count && k < dg->param_count; ++k)
        ok &= dct_json_set(params, e->params[k].key, dct_json_real(dg->params[k], 8));
    ok &= dct_json_set(root, "effect_parameters", params);
    json_t *nu = json_object();
    for (int i = 0; i < DCT_DIAG_NUISANCE; ++i)
        ok &= dct_json_set(nu, dct_diag_nuisance_name(i), dct_json_real(dg->nuisance[i], 6));
    ok &= dct_json_set(root, "plant_factors", nu);
    ok &= dct_json_set(root, "friction_level", dct_json_real(v->level, 8));
    ok &= dct_json_set(root, "friction_fall", dct_json_real(v->fall, 8));
    ok &= dct_json_set(root, "friction_gradient", dct_json_real(v->gradient, 8));
    ok &= dct_json_set(root, "friction_floored_stages", json_integer((json_int_t)v->floored_stages));
    ok &= dct_json_set(root, "friction_fall_fitted", dct_json_real(v->fall_reduced_from, 8));
    const dct_controller_id *ctl = v->controller;
    ok &= dct_json_set(root, "controller_open_loop", json_boolean(ctl && ctl->open_loop));
    ok &= dct_json_set(root, "controller_reason", dct_json_text(ctl ? ctl->reason : "not identified"));
    ok &= dct_json_set(root, "gap_nominal", dct_json_real(dg->gap_before, 6));
    ok &= dct_json_set(root, "gap_heldout_after", dct_json_real(dg->gap_after, 6));
    ok &= dct_json_set(root, "nominal_entry", nom ? entry_json(nom, &ok) : json_null());
    ok &= dct_json_set(root, "recalibrated_entry", rec ? entry_json(rec, &ok) : json_null());
    return dct_json_file_write(path, ok ? root : (json_decref(root), NULL), 10);
}

static void entry_row(FILE *fp, const char *what, const dct_recal_entry *e)
{
    // A failed simulation leaves its metrics NAN: "—", not nan.
    fprintf(fp, "| %s | %.2f | %.3f | %s%s | %s%s | %s | %u | %s | %s |\n", what, e->x[0], e->x[1],
            dct_num(e->on_vehicle.cost, 4).s, e->on_vehicle.feasible ? "" : " (infeasible)",
            dct_num(e->on_nominal.cost, 4).s, e->on_nominal.feasible ? "" : " (infeasible)",
            dct_num(e->on_vehicle.hub_speed_std_rpm, 1).s, e->on_vehicle.stick_slip_count,
            dct_num(e->on_vehicle.friction_loss_j, 0).s, dct_num(e->on_vehicle.shift_time_s, 3).s);
}

static void write_md(FILE *fp, const dct_recal_vehicle *v, const dct_recal_entry *nom, const dct_recal_entry *rec,
                     const char *nominal_path)
{
    const dct_identify_report *id = v->identify;
    const dct_diag_report *dg = v->diagnosis;
    fprintf(fp, "# Recalibration of one vehicle\n\n");
    fprintf(fp,
            "Nominal problem: `%s`. The vehicle's problem: `problem.yaml`; the nominal plant at the same axes: "
            "`nominal/problem.yaml` (docs/recalibrate.md). The file holds the fitted friction at the vehicle's "
            "life, not at its stage: simulate it there, `dctcal simulate problem.yaml --life-km %.0f`.\n\n",
            nominal_path, v->life_km);
    fprintf(fp, "## The vehicle\n\n");
    fprintf(fp, "- **Life**: %.0f km (95 %% interval %.0f .. %.0f km), stage **%s** (identify/identify.md).\n",
            v->life_km, id->life_low_km, id->life_high_km, id->stage);
    fprintf(fp,
            "- **Friction** of the on-coming clutch (and of an off-going clutch's own friction): every stage's "
            "mu_s x %.4f, its fall mu_s - mu_k x %.4f, its gradient x %.4f, so that the law at that life is the "
            "joint fit with the diagnosed effect%s.\n",
            v->level, v->fall, v->gradient,
            v->floored_stages
                ? " (a stage the life does not reach has its mu_k held at the lowest asymptote a problem may give)"
                : "");
    if (isfinite(v->fall_reduced_from)) {
        fprintf(fp,
                "  The fitted fall (x %.4f) would put the asymptote mu_k of a stage that enters the law at this "
                "life below the lowest a problem may give (%g): the file holds the fall x %.4f, "
                "which keeps mu_s and the gradient at lock-up and changes the law only far from lock-up.\n",
                v->fall_reduced_from, DCT_FRICTION_MU_K_LOWEST, v->fall);
    }
    if (isfinite(v->input_torque_nm)) {
        fprintf(fp,
                "- **Input torque** at the command: %.1f N m (the logged engine torque x the fitted factor %.3f); "
                "the vehicle's operating point between the tables' torque breakpoints.\n",
                v->input_torque_nm, dg->nuisance[DIAG_NU_ENGINE_TORQUE]);
    } else {
        fprintf(fp, "- **Input torque**: no engine-torque column; the entry is read and simulated at the torque "
                    "the vehicle's engine gives at the shift's own throttle (as calibrate takes it without torque "
                    "levels).\n");
    }
    fprintf(fp, "- **Effect**: %s", dg->effect);
    const dct_effect_info *e = dct_effect_find(dg->effect);
    for (unsigned k = 0; e && k < e->param_count && k < dg->param_count; ++k)
        fprintf(fp, "%s %s = %.4g %s", k ? "," : ":", e->params[k].key, dg->params[k], e->params[k].unit);
    fprintf(fp, " (confidence %.2f; diagnosis/report.md). ", dg->confidence);
    if (e) {
        fprintf(fp, "Written under `effects` in problem.yaml.\n");
    } else if (strcmp(dg->effect, "sensor_delay") == 0) {
        fprintf(fp,
                "A sensor delay is the recorder's, not the plant's: %s lags by %.4g s, written under `recording` "
                "in problem.yaml (replays of this vehicle's shifts undo it; the calibration does not see it).\n",
                dg->channel, dg->param_count ? dg->params[0] : 0.0);
    } else {
        fprintf(fp, "No effect is named: the vehicle is recalibrated on its identified friction state and plant "
                    "factors alone.\n");
    }
    const dct_controller_id *ctl = v->controller;
    if (ctl && ctl->open_loop) {
        fprintf(fp,
                "- **Controller** as logged (docs/controller-id.md), written into both problem files: off-going "
                "from %.3f bar%s, release after %.3f s at %.2f bar/s; on-coming fill %.2f bar for %.3f s, ramp "
                "from %.3f s",
                ctl->holding_pressure_bar.value, ctl->off_going_step ? " with a step" : " without a step",
                ctl->release_delay_s.value, ctl->release_rate_bar_per_s.value, ctl->fill_pressure_bar.value,
                ctl->fill_pulse_time_s.value, ctl->fill_time_s.value);
        if (ctl->torque_identified) {
            fprintf(fp, "; engine torque cut by %.1f %% after %.3f s until synchronisation, restored over %.3f s",
                    100.0 * ctl->torque_fraction.value, ctl->torque_delay_s.value,
                    isfinite(ctl->torque_restore_time_s.value) ? ctl->torque_restore_time_s.value : 0.0);
        } else {
            fprintf(fp, "; engine torque reduction not identified (%s)", ctl->torque_reason);
        }
        fprintf(fp, ".\n");
    } else {
        fprintf(fp,
                "- **Controller**: the logged commands are not an open-loop controller (%s); the problem's own "
                "controller is kept.\n",
                ctl ? ctl->reason : "not identified");
    }
    if (!dg->holdout) {
        fprintf(fp, "- **Warning: one shift only.** The diagnosis could hold no shift out, so its verdict was scored "
                    "on the shift it was fitted to (docs/diagnose.md); give recalibrate two or more shifts at "
                    "different calibrations before flashing what it writes.\n");
    }
    fprintf(fp, "- **Gap** (normalised, docs/diagnose.md): nominal model %s, held out after the fit %s.\n\n",
            dct_num(dg->gap_before, 2).s, dct_num(dg->gap_after, 2).s);
    fprintf(fp, "| plant factor | fitted |\n|---|---|\n");
    for (int i = 0; i < DCT_DIAG_NUISANCE; ++i)
        fprintf(fp, "| %s | %.4f |\n", dct_diag_nuisance_name(i), dg->nuisance[i]);
    fprintf(fp, "\nEvery factor is written into problem.yaml: the engine-torque factor scales the engine map and is "
                "engine.reported_torque_factor (what the engine's torque report is off by), the vehicle-speed gain "
                "is vehicle.speed_reading_gain; the others scale the plant.\n\n");
    if (!nom || !rec) {
        fprintf(fp, "## The entries\n\nNot made (--problem-only): calibrate problem.yaml and nominal/problem.yaml "
                    "to get them.\n");
        return;
    }
    fprintf(fp, "## The entry at %.0f km and %.1f N m%s\n\n", v->life_km, v->entry_torque_nm,
            isfinite(v->input_torque_nm) ? "" : " (no logged torque: the vehicle's model's at the shift's throttle)");
    fprintf(fp, "![both tables over life at the vehicle's torque](recalibration.png)\n\n");
    fprintf(fp, "Each table's entry at the vehicle's life and input torque, read between the breakpoints as the TCU "
                "reads its maps (bilinear, held at the axes' ends), simulated at that operating point.\n\n");
    fprintf(fp,
            "| entry | rise rate bar/s | max pressure bar | cost on the vehicle's model | cost on the nominal model "
            "| hub std rpm | stick-slips | friction loss J | shift time s |\n|---|---|---|---|---|---|---|---|---|\n");
    entry_row(fp, "nominal", nom);
    entry_row(fp, "recalibrated", rec);
    double gain = nom->on_vehicle.cost - rec->on_vehicle.cost;
    fprintf(fp,
            "\nOn the vehicle's model the recalibrated entry costs %.4f %s than the nominal one (%.2f %%). "
            "The metrics columns are on the vehicle's model. That model is what the recalibration searched, "
            "so the recalibrated entry wins there by construction up to the search's accuracy; what it is worth "
            "on the real vehicle is what the vehicle's model is worth (the held-out gap above).\n",
            fabs(gain), gain >= 0.0 ? "less" : "more",
            nom->on_vehicle.cost > 0.0 ? 100.0 * gain / nom->on_vehicle.cost : 0.0);
}

/// recalibration.dat: life km, then rise rate and max pressure of the nominal and the
/// recalibrated table at the vehicle's torque; a blank line; the vehicle's two entries.
static dct_status write_curves(const dct_recal_vehicle *v, const dct_recal_entry *nom, const dct_recal_entry *rec,
                               const dct_recal_curves *c, const char *dir)
{
    char path[DCT_PATH_MAX];
    dct_atomic_file f;
    if (!dct_path_fits(dct_path_join(path, sizeof path, dir, "recalibration.dat")) ||
        dct_atomic_open(&f, path) != DCT_OK)
        return DCT_ERR_IO;
    fprintf(f.fp, "# life_km nominal_rise nominal_max recalibrated_rise recalibrated_max\n");
    for (size_t k = 0; k < c->count; ++k) {
        fprintf(f.fp, "%.9g %.9g %.9g %.9g %.9g\n", c->life_km[k], c->nominal[k][0], c->nominal[k][1],
                c->recalibrated[k][0], c->recalibrated[k][1]);
    }
    fprintf(f.fp, "\n\n%.9g %.9g %.9g %.9g %.9g\n", v->life_km, nom->x[0], nom->x[1], rec->x[0], rec->x[1]);
    if (ferror(f.fp)) {
        dct_atomic_abort(&f);
        return DCT_ERR_IO;
    }
    return dct_atomic_commit(&f);
}

static dct_status write_picture(const dct_recal_vehicle *v, const dct_recal_curves *c, const char *dir, char *err,
                                size_t err_size)
{
    dct_plot *p = dct_plot_create(1200, 900);
    if (!p) return DCT_ERR_NOMEM;
    char title[256], torque[64];
    snprintf(torque, sizeof torque, "%.0f N m%s", v->entry_torque_nm,
             isfinite(v->input_torque_nm) ? "" : " (the model's at the shift's throttle)");
    snprintf(title, sizeof title, "The vehicle's tables against the nominal car's, at %s (life %.0f km, effect %s)",
             torque, v->life_km, v->diagnosis->effect);
    dct_plot_cmd(p,
                 "set multiplot layout 2,1 title %s noenhanced\nset grid\nset key outside right top vertical Left "
                 "reverse noenhanced\nset xlabel 'clutch life (1000 km)'\nset arrow 1 from %.9g, graph 0 to %.9g, "
                 "graph 1 nohead dt 3 lc rgb '#555555'\n",
                 dct_plot_label(p, title), v->life_km / 1000.0, v->life_km / 1000.0);
    static const char *const what[2] = {"rise rate (bar/s)", "maximum pressure (bar)"};
    for (int d = 0; d < 2; ++d) {
        dct_plot_cmd(p,
                     "unset arrow 2\nunset arrow 3\nset arrow 2 from graph 0, first %.9g to graph 1, first %.9g "
                     "nohead dt 2 lc rgb '#555555'\nset arrow 3 from graph 0, first %.9g to graph 1, first %.9g "
                     "nohead dt 2 lc rgb '#555555'\nset yrange [%.9g:%.9g]\n",
                     c->lower[d], c->lower[d], c->upper[d], c->upper[d],
                     c->lower[d] - 0.05 * (c->upper[d] - c->lower[d]),
                     c->upper[d] + 0.05 * (c->upper[d] - c->lower[d]));
        dct_plot_cmd(p,
                     "set ylabel '%s (dashed: search bounds)'\nplot 'recalibration.dat' index 0 u ($1/1000):%d w lp pt "
                     "7 ps 0.8 lw 2 "
                     "lc rgb '#1f77b4' t 'nominal table', '' index 0 u ($1/1000):%d w lp pt 5 ps 0.8 lw 2 "
                     "lc rgb '#d62728' t 'recalibrated table', '' index 1 u ($1/1000):%d w p pt 6 ps 2.5 lw 2 "
                     "lc rgb '#1f77b4' t 'nominal entry at the vehicle', '' index 1 u ($1/1000):%d w p pt 4 ps 2.5 "
                     "lw 2 lc rgb '#d62728' t 'recalibrated entry at the vehicle'\n",
                     what[d], 2 + d, 4 + d, 2 + d, 4 + d);
    }
    dct_plot_cmd(p, "unset multiplot\n");
    dct_status st = dct_plot_run(p, dir, "recalibration.png", err, err_size);
    dct_plot_destroy(p);
    return st;
}

const char *const dct_recal_result_names[] = {"recalibration.json", "recalibration.md", "recalibration.dat",
                                              "recalibration.png", NULL};

dct_status dct_recal_write_report(const dct_recal_vehicle *v, const dct_recal_entry *nominal,
                                  const dct_recal_entry *recalibrated, const dct_recal_curves *curves,
                                  const char *nominal_path, const char *dir, char *err, size_t err_size)
{
    char path[DCT_PATH_MAX];
    if (curves && nominal && recalibrated) {
        if (write_curves(v, nominal, recalibrated, curves, dir) != DCT_OK) {
            snprintf(err, err_size, "cannot write %s/recalibration.dat", dir);
            return DCT_ERR_IO;
        }
        char why[512];
        if (write_picture(v, curves, dir, why, sizeof why) != DCT_OK) {
            snprintf(err, err_size, "cannot draw %s/recalibration.png: %s", dir, why);
            return DCT_ERR_IO;
        }
    }
    if (!dct_path_fits(dct_path_join(path, sizeof path, dir, "recalibration.json")) ||
        write_json(v, nominal, recalibrated, path) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s/recalibration.json", dir);
        return DCT_ERR_IO;
    }
    dct_atomic_file f;
    if (!dct_path_fits(dct_path_join(path, sizeof path, dir, "recalibration.md")) ||
        dct_atomic_open(&f, path) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s/recalibration.md", dir);
        return DCT_ERR_IO;
    }
    write_md(f.fp, v, nominal, recalibrated, nominal_path);
    if (ferror(f.fp)) {
        dct_atomic_abort(&f);
        snprintf(err, err_size, "cannot write %s/recalibration.md", dir);
        return DCT_ERR_IO;
    }
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s/recalibration.md", dir);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}
