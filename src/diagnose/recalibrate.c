// SPDX-License-Identifier: MIT
#define _XOPEN_SOURCE 700 // realpath
/// One vehicle's problem file from its identification and diagnosis (dctcal/recalibrate.h,
/// docs/recalibrate.md). The nominal file is edited key by key (dctcal/problem_edit.h), so what
/// the user wrote stays as written and only the fitted values and the axes change.
#include "dctcal/recalibrate.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dctcal/calibrate.h"
#include "dctcal/friction.h"
#include "dctcal/fsutil.h"
#include "dctcal/problem_edit.h"
#include "diagnose/nuisance.h"

enum {
    KEY_CAP = 160
};

/// Mean logged engine torque over the 50 ms before the command (NAN without the column).
static double torque_before_command(const dct_measured *m)
{
    if (!m->engine_torque_nm) return NAN;
    double sum = 0.0;
    size_t n = 0;
    for (size_t i = 0; i < m->sample_count; ++i) {
        double t = m->time_s[i];
        if (t >= m->shift_command_s - 0.05 && t < m->shift_command_s) {
            sum += m->engine_torque_nm[i];
            ++n;
        }
    }
    return n ? sum / (double)n : NAN;
}

static const dct_friction_stage_def *stage_named(const dct_friction_def *fd, const char *name)
{
    for (unsigned s = 0; s < fd->stage_count; ++s) {
        if (strcmp(fd->stages[s].name, name) == 0) return &fd->stages[s];
    }
    return NULL;
}

/// The lowest asymptote the file is given is the loader's (DCT_FRICTION_MU_K_LOWEST). One below
/// the floor mu_min is written as fitted: the replays that made the fit ran the same law, which
/// meets the floor at a finite slip, so the file reproduces it exactly.

/// The vehicle's stage: the nominal one with the fitted level, fall and gradient (dct_recal_vehicle),
/// its asymptote held at the loader's lowest when the fall would take it below; alpha from
/// the loader's gradient rule.
static void scaled_stage(const dct_friction_def *fd, unsigned s, const dct_recal_vehicle *v, bool floored,
                         dct_friction_stage_def *out)
{
    const dct_friction_stage_def *st = &fd->stages[s];
    *out = *st;
    out->mu_s = v->level * st->mu_s;
    out->mu_k = out->mu_s - v->fall * (st->mu_s - st->mu_k);
    if (floored) out->mu_k = DCT_FRICTION_MU_K_LOWEST;
    out->k_per_mps = v->gradient * st->k_per_mps;
    out->alpha_s_per_m = out->mu_s > out->mu_k ? -out->k_per_mps / (out->mu_s - out->mu_k) : 0.0;
}

/// True when stage s's values enter the law at life_km (docs/model.md §6: each stage sits at its
/// range's midpoint, linear between midpoints, constant beyond the outer ones).
static bool stage_enters(const dct_friction_def *fd, unsigned s, double life_km)
{
    double prev = s > 0 ? 0.5 * (fd->stages[s - 1].life_start_km + fd->stages[s - 1].life_end_km) : -INFINITY;
    double next =
        s + 1 < fd->stage_count ? 0.5 * (fd->stages[s + 1].life_start_km + fd->stages[s + 1].life_end_km) : INFINITY;
    return life_km > prev && life_km < next;
}

/// Checks every scaled stage (docs/problem-format.md, frictions); a stage whose asymptote the fall
/// takes below the loader's lowest is held there unless it enters the law at the vehicle's life. A
/// fall the file cannot hold at a stage that enters is reduced until that stage's asymptote is the
/// lowest: mu_s and the gradient at lock-up stay the fitted ones, only the shape far from lock-up
/// changes (fall_reduced_from says from what).
static bool scaled_law_valid(const dct_friction_def *fd, dct_recal_vehicle *v, char *err, size_t err_size)
{
    v->fall_reduced_from = NAN;
    for (unsigned s = 0; s < fd->stage_count && s < 64; ++s) {
        const dct_friction_stage_def *st = &fd->stages[s];
        double gap = st->mu_s - st->mu_k, floor_mu = DCT_FRICTION_MU_K_LOWEST + 1e-5;
        if (stage_enters(fd, s, v->life_km) && gap > 0.0 && v->level * st->mu_s - v->fall * gap < floor_mu) {
            double most = (v->level * st->mu_s - floor_mu) / gap;
            if (most > 0.0) {
                if (!isfinite(v->fall_reduced_from)) v->fall_reduced_from = v->fall;
                v->fall = most;
            }
        }
    }
    for (unsigned s = 0; s < fd->stage_count && s < 64; ++s) {
        dct_friction_stage_def st;
        scaled_stage(fd, s, v, false, &st);
        if (st.mu_k <= DCT_FRICTION_MU_K_LOWEST && !stage_enters(fd, s, v->life_km)) {
            v->floored_stages |= (uint64_t)1 << s;
            scaled_stage(fd, s, v, true, &st);
        }
        // The loader's rules (src/problem/validate.c): without a fall only eq. (10) cannot carry k
        // (a linear stage without mu_k is eq. 11 alone, any finite k)
        bool k_ok = st.mu_k < st.mu_s                     ? st.k_per_mps <= 0.0
                    : fd->law == DCT_FRICTION_EXPONENTIAL ? fabs(st.k_per_mps) <= DCT_FRICTION_GRADIENT_TOLERANCE
                                                          : isfinite(st.k_per_mps);
        bool ok = st.mu_s > fd->mu_min && st.mu_s <= 1.0 && st.mu_k >= DCT_FRICTION_MU_K_LOWEST && st.mu_k <= st.mu_s &&
                  k_ok && st.alpha_s_per_m >= 0.0;
        if (!ok) {
            snprintf(err, err_size,
                     "the fitted friction (level x %.4f, fall x %.4f, gradient x %.4f of the law at %.0f km) makes "
                     "stage '%s' of friction '%s' invalid (mu_s %.4g, mu_k %.4g, k %.4g 1/(m/s)): it is not a law "
                     "of the problem's form",
                     v->level, v->fall, v->gradient, v->life_km, st.name, fd->name, st.mu_s, st.mu_k, st.k_per_mps);
            return false;
        }
    }
    return true;
}

dct_status dct_recal_vehicle_make(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                  const dct_identify_report *identify, const dct_diag_report *diagnosis,
                                  dct_recal_vehicle *v, char *err, size_t err_size)
{
    memset(v, 0, sizeof *v);
    v->identify = identify;
    v->diagnosis = diagnosis;
    v->life_km = DCT_RECAL_LIFE_STEP_KM * round(identify->life_km / DCT_RECAL_LIFE_STEP_KM);
    double torque = 0.0, throttle = shift_count ? shifts[0]->throttle : NAN;
    size_t with_torque = 0;
    for (size_t i = 0; i < shift_count; ++i) {
        double t = torque_before_command(shifts[i]);
        if (isfinite(t)) {
            torque += t;
            ++with_torque;
        }
        if (shifts[i]->throttle != throttle) throttle = NAN;
    }
    v->input_torque_nm = with_torque == shift_count && with_torque > 0
                             ? torque / (double)with_torque * diagnosis->nuisance[DIAG_NU_ENGINE_TORQUE]
                             : NAN;
    v->throttle = throttle;
    v->entry_torque_nm = NAN;
    if (model->on_coming_clutch < 0) {
        snprintf(err, err_size, "the problem has no shift: nothing to recalibrate");
        return DCT_ERR_VALUE;
    }
    const dct_friction_def *fd = &model->frictions[model->clutches[model->on_coming_clutch].friction];
    const dct_friction_stage_def *ref = stage_named(fd, diagnosis->stage);
    if (!ref) {
        snprintf(err, err_size, "the friction state was fitted at stage '%s', not one stage of friction '%s'",
                 identify->reference_stage, fd->name);
        return DCT_ERR_VALUE;
    }
    // The diagnosis fitted its friction factors at its stage; the file's law is moved so that
    // at the vehicle's life it gives the fitted law. The law is linear in mu_s, mu_k and k along
    // life, so a level on mu_s, a factor on the fall mu_s - mu_k and one on k, the same for
    // every stage, do it exactly.
    dct_friction_stage_def fitted;
    diag_nuisance_stage(ref, diagnosis->nuisance[DIAG_NU_FRICTION_LEVEL], diagnosis->nuisance[DIAG_NU_FRICTION_DROP],
                        diagnosis->nuisance[DIAG_NU_FRICTION_DECAY], &fitted);
    dct_friction_params law;
    if (dct_friction_for_life(fd, v->life_km, &law) != DCT_OK) {
        snprintf(err, err_size, "life %.0f km: outside the friction's life law", v->life_km);
        return DCT_ERR_VALUE;
    }
    double gap = law.mu_s - law.mu_k, fitted_gap = fitted.mu_s - fitted.mu_k;
    if (gap <= 0.0 && fitted_gap > 0.0) {
        snprintf(err, err_size,
                 "the friction's law has no fall at %.0f km, the fitted one has: not a law of the "
                 "problem's form",
                 v->life_km);
        return DCT_ERR_VALUE;
    }
    v->level = fitted.mu_s / law.mu_s;
    v->fall = gap > 0.0 ? fitted_gap / gap : 1.0;
    v->gradient = law.k_per_mps != 0.0 ? fitted.k_per_mps / law.k_per_mps : 1.0;
    return scaled_law_valid(fd, v, err, err_size) ? DCT_OK : DCT_ERR_VALUE;
}

/* ---- writing the file ---- */

typedef struct edit_ctx {
    dct_problem_doc *doc;
    char *err;
    size_t err_size;
    dct_status st;
} edit_ctx;

/// A fitted value to DCT_RECAL_DIGITS significant digits: the fits are not better than that, and
/// the file is for people to read.
static double rounded(double v)
{
    if (v == 0.0 || !isfinite(v)) return v;
    double scale = pow(10.0, DCT_RECAL_DIGITS - 1 - (int)floor(log10(fabs(v))));
    return round(v * scale) / scale;
}

static void set_number(edit_ctx *c, double v, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void set_number(edit_ctx *c, double v, const char *fmt, ...)
{
    if (c->st != DCT_OK) return;
    v = rounded(v);
    char path[KEY_CAP];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(path, sizeof path, fmt, ap);
    va_end(ap);
    c->st = dct_problem_doc_set_number(c->doc, path, v, c->err, c->err_size);
}

/// The vehicle's operating point: its throttle (the tables keep the problem's axes, the TCU's
/// breakpoints; the vehicle's entry is read between them).
static void edit_axes(edit_ctx *c, const dct_recal_vehicle *v)
{
    if (isfinite(v->throttle)) set_number(c, v->throttle, "shift.throttle");
}

static void set_word(edit_ctx *c, const char *path, const char *word)
{
    if (c->st == DCT_OK) c->st = dct_problem_doc_set_word(c->doc, path, word, c->err, c->err_size);
}

static void controller_key(void *ctx, const char *path, double number, const char *word)
{
    edit_ctx *c = ctx;
    if (word) {
        set_word(c, path, word);
    } else {
        set_number(c, number, "%s", path);
    }
}

/// The vehicle's own controller as its logs show it (docs/controller-id.md: the key paths and
/// the fields they come from).
static void edit_controller(edit_ctx *c, const dct_problem *p, const dct_controller_id *id)
{
    if (!id || !id->open_loop || !p->shift) return;
    (void)dct_controller_id_keys(id, p->engine != NULL, dct_problem_doc_has(c->doc, "engine.intervention"),
                                 controller_key, c);
}

/// The friction of every clutch (nuisance.c scales both clutches' friction with the fitted
/// factors): the on-coming clutch's law as dct_recal_vehicle_make checked it, another friction
/// (the off-going clutch's own) with the same three factors, a stage's asymptote held at the
/// loader's lowest (DCT_FRICTION_MU_K_LOWEST) where the fall takes it below (the written file is
/// loaded back: any other invalid stage fails the run with the loader's message).
static void edit_frictions(edit_ctx *c, const dct_problem *p, const dct_recal_vehicle *v)
{
    const char *on_coming = NULL;
    for (unsigned i = 0; p->shift && i < p->clutch_count; ++i) {
        if (strcmp(p->clutches[i].name, p->shift->on_coming_clutch) == 0) on_coming = p->clutches[i].friction;
    }
    for (unsigned i = 0; on_coming && i < p->friction_count; ++i) {
        const dct_friction_def *fd = &p->frictions[i];
        bool own = strcmp(fd->name, on_coming) == 0, used = own;
        for (unsigned j = 0; j < p->clutch_count; ++j) used = used || strcmp(p->clutches[j].friction, fd->name) == 0;
        if (!used) continue;
        for (unsigned s = 0; s < fd->stage_count; ++s) {
            dct_friction_stage_def st;
            scaled_stage(fd, s, v, own && s < 64 && ((v->floored_stages >> s) & 1u), &st);
            if (!own && st.mu_k <= DCT_FRICTION_MU_K_LOWEST) scaled_stage(fd, s, v, true, &st);
            set_number(c, st.mu_s, "frictions[%u].stages[%u].mu_s", i, s);
            set_number(c, st.mu_k, "frictions[%u].stages[%u].mu_k", i, s);
            set_number(c, st.k_per_mps, "frictions[%u].stages[%u].k_per_mps", i, s);
            // alpha follows from k (the loader derives it); a given alpha would have to agree to 1e-9
            char key[KEY_CAP];
            snprintf(key, sizeof key, "frictions[%u].stages[%u].alpha_s_per_m", i, s);
            if (c->st == DCT_OK) c->st = dct_problem_doc_remove(c->doc, key, c->err, c->err_size);
        }
    }
}

/// The fitted plant factors (nuisance.c's mapping onto the problem, made permanent).
static void edit_plant(edit_ctx *c, const dct_problem *p, const dct_recal_vehicle *v)
{
    const double *f = v->diagnosis->nuisance;
    const char *engine = p->engine ? p->engine->body : "";
    const char *wheels = p->vehicle ? p->vehicle->body : "";
    for (unsigned i = 0; i < p->body_count; ++i) {
        bool is_engine = strcmp(p->bodies[i].name, engine) == 0, is_wheels = strcmp(p->bodies[i].name, wheels) == 0;
        double k = is_engine ? f[DIAG_NU_ENGINE_INERTIA] : is_wheels ? 1.0 : f[DIAG_NU_TRANSMISSION_INERTIA];
        if (k != 1.0) set_number(c, p->bodies[i].inertia_kgm2 * k, "bodies[%u].inertia_kgm2", i);
    }
    for (unsigned i = 0; i < p->shaft_count; ++i) {
        const dct_shaft_def *sh = &p->shafts[i];
        bool damper = strcmp(sh->from, engine) == 0 || strcmp(sh->to, engine) == 0;
        double k = damper ? f[DIAG_NU_DAMPER_STIFFNESS] : f[DIAG_NU_DRIVELINE_STIFFNESS];
        if (k != 1.0) set_number(c, sh->stiffness_nm_per_rad * k, "shafts[%u].stiffness_nm_per_rad", i);
    }
    // a factor of 1 leaves the user's value as written (not rounded to DCT_RECAL_DIGITS)
    if (p->vehicle && f[DIAG_NU_VEHICLE_MASS] != 1.0)
        set_number(c, p->vehicle->mass_kg * f[DIAG_NU_VEHICLE_MASS], "vehicle.mass_kg");
    if (p->vehicle && f[DIAG_NU_ROAD_LOAD] != 1.0) {
        set_number(c, p->vehicle->rolling_resistance_coefficient * f[DIAG_NU_ROAD_LOAD],
                   "vehicle.rolling_resistance_coefficient");
        set_number(c, p->vehicle->drag_coefficient * f[DIAG_NU_ROAD_LOAD], "vehicle.drag_coefficient");
    }
    if (f[DIAG_NU_DAMPING] != 1.0) set_number(c, p->solver.damping_scale * f[DIAG_NU_DAMPING], "solver.damping_scale");
    // The two recording gains: what this vehicle's torque report and speed reading are off by.
    if (p->engine && f[DIAG_NU_ENGINE_TORQUE] != 1.0)
        set_number(c, p->engine->reported_torque_factor * f[DIAG_NU_ENGINE_TORQUE], "engine.reported_torque_factor");
    if (p->vehicle && f[DIAG_NU_VEHICLE_SPEED_GAIN] != 1.0)
        set_number(c, p->vehicle->speed_reading_gain * f[DIAG_NU_VEHICLE_SPEED_GAIN], "vehicle.speed_reading_gain");
    for (unsigned r = 0; p->engine && f[DIAG_NU_ENGINE_TORQUE] != 1.0 && r < p->engine->map_count; ++r) {
        for (unsigned j = 0; j < p->engine->map[r].torque_count; ++j) {
            set_number(c, p->engine->map[r].torque_nm[j] * f[DIAG_NU_ENGINE_TORQUE], "engine.map[%u].torque_nm[%u]", r,
                       j);
        }
    }
    edit_frictions(c, p, v);
}

dct_status dct_recal_entry_torque(const dct_problem *vehicle, const dct_model *model, const dct_recal_vehicle *v,
                                  double *torque_nm, char *err, size_t err_size)
{
    *torque_nm = v->input_torque_nm;
    if (isfinite(*torque_nm)) return DCT_OK;
    dct_problem own = *vehicle; // shallow: levels_make only reads it
    own.calibration.torque_level_count = 0;
    dct_calib_level *levels = NULL;
    size_t n = 0;
    dct_status st = dct_calib_levels_make(&own, model, &levels, &n, err, err_size);
    if (st == DCT_OK) *torque_nm = levels[0].input_torque_nm;
    dct_calib_levels_free(levels, n);
    return st;
}

void dct_recal_effects(const dct_effects *problem_fx, const dct_diag_report *diagnosis, dct_effects *out)
{
    *out = *problem_fx;
    const dct_effect_info *e = dct_effect_find(diagnosis->effect);
    if (!e) return; // none, unknown, sensor_delay
    dct_effects fitted;
    memset(&fitted, 0, sizeof fitted);
    double values[DCT_EFFECT_MAX_PARAMS] = {0};
    for (unsigned k = 0; k < e->param_count && k < diagnosis->param_count; ++k) values[k] = diagnosis->params[k];
    dct_effect_switch_on(e, values, &fitted);
    *out = dct_effects_overlay(problem_fx, &fitted);
}

/// Whether the effects marked in `listed` (and active in fx), switched on in a zero set in table
/// order as the loader does, give fx back bit for bit.
static bool listing_gives(const bool *listed, size_t n, const dct_effects *fx)
{
    dct_effects back;
    memset(&back, 0, sizeof back);
    for (size_t i = 0; i < n; ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        if (!listed[i] || !dct_effect_active(e, fx)) continue;
        double values[DCT_EFFECT_MAX_PARAMS] = {0};
        for (unsigned k = 0; k < e->param_count; ++k) values[k] = dct_effect_get(e, k, fx);
        dct_effect_switch_on(e, values, &back);
    }
    return memcmp(&back, fx, sizeof back) == 0;
}

/// The `effects` section of the vehicle's plant (dct_recal_effects) when a plant effect is named:
/// written whole, since the diagnosed effect may replace a field the problem's effects share
/// (hydraulic_lag and pressure_overshoot share the lag; the loader refuses two values of it).
/// It lists the problem's effects and the diagnosed one when they give that plant, else every
/// effect active in it (a lag of pressure_overshoot is also a hydraulic_lag's). A sensor delay is
/// the recording's, not the plant's: reported, not written.
/// A sensor-delay verdict: the lagging channel and its delay under `recording` (a property of
/// the vehicle's recorder, which replays of its shifts undo; docs/problem-format.md).
static void edit_recording(edit_ctx *c, const dct_diag_report *d)
{
    if (c->st != DCT_OK || strcmp(d->effect, "sensor_delay") != 0 || !d->channel[0] || d->param_count < 1) return;
    c->st = dct_problem_doc_set_word(c->doc, "recording.delay_channel", d->channel, c->err, c->err_size);
    set_number(c, d->params[0], "recording.delay_s");
}

static void edit_effect(edit_ctx *c, const dct_problem *p, const dct_diag_report *d)
{
    edit_recording(c, d);
    if (c->st != DCT_OK || !dct_effect_find(d->effect)) return;
    dct_effects fx;
    dct_recal_effects(&p->effects, d, &fx);
    if (dct_effects_listable(&fx, c->err, c->err_size) != DCT_OK) {
        c->st = DCT_ERR_VALUE;
        return;
    }
    bool listed[64] = {false}, every[64] = {false};
    size_t n = dct_effect_count() < 64 ? dct_effect_count() : 64;
    for (size_t i = 0; i < n; ++i) {
        char key[KEY_CAP];
        snprintf(key, sizeof key, "effects.%s", dct_effect_at(i)->name);
        listed[i] = strcmp(dct_effect_at(i)->name, d->effect) == 0 || dct_problem_doc_has(c->doc, key);
        every[i] = true;
    }
    const bool *names = listing_gives(listed, n, &fx) ? listed : every;
    c->st = dct_problem_doc_remove(c->doc, "effects", c->err, c->err_size);
    for (size_t i = 0; i < n; ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        if (!names[i] || !dct_effect_active(e, &fx)) continue;
        for (unsigned k = 0; k < e->param_count; ++k) {
            set_number(c, dct_effect_get(e, k, &fx), "effects.%s.%s", e->name, e->params[k].key);
        }
    }
}

/// A label map named relative to the nominal file's folder, made absolute (the vehicle's file
/// lives elsewhere).
static void edit_label_map(edit_ctx *c, const dct_problem *p, const char *nominal_path)
{
    const char *map = p->calibration.label_map;
    if (!map[0] || map[0] == '/' || c->st != DCT_OK) return;
    char dir[DCT_PATH_MAX], joined[2 * DCT_PATH_MAX], real[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", nominal_path);
    char *slash = strrchr(dir, '/');
    if (slash) {
        *slash = '\0';
    } else {
        snprintf(dir, sizeof dir, ".");
    }
    snprintf(joined, sizeof joined, "%s/%s", dir, map);
    if (!realpath(joined, real)) {
        snprintf(c->err, c->err_size, "calibration.label_map '%s': cannot resolve %s", map, joined);
        c->st = DCT_ERR_IO;
        return;
    }
    c->st = dct_problem_doc_set_string(c->doc, "calibration.label_map", real, c->err, c->err_size);
}

dct_status dct_recal_write_problem(const dct_problem *nominal, const char *nominal_path, const dct_recal_vehicle *v,
                                   bool corrected, const char *out_path, char *err, size_t err_size)
{
    edit_ctx c = {NULL, err, err_size, DCT_OK};
    c.st = dct_problem_doc_read(nominal_path, &c.doc, err, err_size);
    if (c.st != DCT_OK) return c.st;
    edit_axes(&c, v);
    edit_controller(&c, nominal, v->controller);
    if (corrected) {
        edit_plant(&c, nominal, v);
        edit_effect(&c, nominal, v->diagnosis);
    }
    edit_label_map(&c, nominal, nominal_path);
    char header[1024];
    snprintf(header, sizeof header, "Written by dctcal recalibrate from %s (docs/recalibrate.md).\n%s", nominal_path,
             corrected
                 ? "The vehicle's plant: the identified friction state, the diagnosed effect and the fitted plant "
                   "factors,\nat the vehicle's throttle; the calibration axes are the nominal problem's."
                 : "The nominal plant at the vehicle's throttle; the calibration axes are the nominal problem's.");
    if (c.st == DCT_OK) c.st = dct_problem_doc_write(c.doc, out_path, header, err, err_size);
    dct_problem_doc_free(c.doc);
    if (c.st != DCT_OK) return c.st;
    dct_problem *back = NULL;
    dct_problem_error pe;
    if (dct_problem_load(out_path, &back, &pe) != DCT_OK) {
        snprintf(err, err_size, "the written problem does not load: %s", pe.message);
        unlink(out_path);
        return DCT_ERR_VALUE;
    }
    dct_problem_free(back);
    return DCT_OK;
}
