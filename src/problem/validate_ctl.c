// SPDX-License-Identifier: MIT
// Pass 3c of the problem loader (problem_impl.h): the keys of a vehicle's own open-loop shift
// controller (docs/problem-format.md): the fill pulse, the off-going release's start and step,
// the engine's open-loop torque reduction; and its two recording gains (the engine's torque
// report, the speed reading). Kept apart from validate.c so that each stays small.
#include <math.h>
#include <stdio.h>

#include "problem/problem_impl.h"

static const double MAX_DURATION_S = 10.0; ///< as validate.c: keeps a run's time finite

/// "key 'PATH': value 'TEXT': expected WHAT" at the key's line; the value shown is the file's
/// text, or the default's value when the file did not give the key.
static dct_status fail(const char *file, const key_map *km, dct_problem_error *err, const char *path, double x,
                       const char *what)
{
    const key_entry *e = dct_problem_key_map_find(km, path);
    char shown[64];
    snprintf(shown, sizeof shown, "%.9g (default)", x);
    const char *text = e != NULL && e->kind == NODE_SCALAR ? km->chars + e->text_off : shown;
    return dct_problem_set_error(err, DCT_ERR_VALUE, file, dct_problem_key_map_line(km, path),
                                 "key '%s': value '%s': expected %s", path, text, what);
}

/// lo <= x <= hi (hi_open: x < hi), finite.
static bool within(double x, double lo, double hi, bool hi_open)
{
    return isfinite(x) && x >= lo && (hi_open ? x < hi : x <= hi);
}

dct_status dct_problem_validate_vehicle_controller(const char *file, const key_map *km, dct_problem_error *err,
                                                   const dct_problem *p)
{
    char what[160];
    if (p->vehicle != NULL && !within(p->vehicle->speed_reading_gain, 0.8, 1.25, false)) {
        return fail(file, km, err, "vehicle.speed_reading_gain", p->vehicle->speed_reading_gain,
                    "a value in [0.8, 1.25] (plausibility bound: a rolling radius 20 % off)");
    }
    if (p->engine != NULL && !within(p->engine->reported_torque_factor, 0.5, 2.0, false)) {
        return fail(file, km, err, "engine.reported_torque_factor", p->engine->reported_torque_factor,
                    "a value in [0.5, 2] (plausibility bound)");
    }
    const dct_recording_def *rec = &p->recording;
    if (!within(rec->delay_s, 0.0, 0.1, false)) {
        return fail(file, km, err, "recording.delay_s", rec->delay_s,
                    "a value in [0, 0.1] s (a speed channel's lag behind the others; docs/problem-format.md)");
    }
    if (rec->delay_s > 0.0 && rec->delay_channel == DCT_RECORDING_NONE) {
        return fail(file, km, err, "recording.delay_s", rec->delay_s,
                    "0 without a recording.delay_channel (the channel that lags)");
    }
    const dct_shift_def *s = p->shift;
    if (s != NULL) {
        snprintf(what, sizeof what, "a value in (0, %g], at most shift.fill_time_s", s->fill_time_s);
        if (!(within(s->fill_pulse_time_s, 0.0, s->fill_time_s, false) && s->fill_pulse_time_s > 0.0)) {
            return fail(file, km, err, "shift.fill_pulse_time_s", s->fill_pulse_time_s, what);
        }
        snprintf(what, sizeof what, "a value in [0, %g] (bound that keeps the run's time and memory finite)",
                 MAX_DURATION_S);
        if (!within(s->off_going_release_delay_s, 0.0, MAX_DURATION_S, false)) {
            return fail(file, km, err, "shift.off_going_release_delay_s", s->off_going_release_delay_s, what);
        }
    }
    if (p->engine == NULL) {
        return DCT_OK;
    }
    const dct_torque_reduction_def *r = &p->engine->torque_reduction;
    if (!within(r->fraction, 0.0, 1.0, true)) {
        return fail(file, km, err, "engine.torque_reduction.fraction", r->fraction, "a value in [0, 1)");
    }
    snprintf(what, sizeof what, "a value in [0, %g] (bound that keeps the run's time and memory finite)",
             MAX_DURATION_S);
    if (!within(r->delay_s, 0.0, MAX_DURATION_S, false)) {
        return fail(file, km, err, "engine.torque_reduction.delay_s", r->delay_s, what);
    }
    if (!within(r->restore_time_s, 0.0, MAX_DURATION_S, false)) {
        return fail(file, km, err, "engine.torque_reduction.restore_time_s", r->restore_time_s, what);
    }
    if (r->enabled && p->engine->intervention.enabled) {
        const char *path = "engine.torque_reduction.enabled";
        return dct_problem_set_error(err, DCT_ERR_VALUE, file, dct_problem_key_map_line(km, path),
                                     "key '%s': value 'true': expected false while engine.intervention is enabled "
                                     "(one engine torque path: the open-loop reduction or the intervention PID)",
                                     path);
    }
    return DCT_OK;
}
