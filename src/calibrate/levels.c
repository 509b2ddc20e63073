// SPDX-License-Identifier: MIT
/// Torque levels of the calibration maps: the throttle of each input torque, its model, the
/// points at each level and the torque-capacity reserve (docs/calibration.md).
#include "dctcal/calibrate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/friction.h"
#include "dctcal/interp.h"
#include "dctcal/signal.h"

static const double RPM_PER_RADPS = 9.549296585513721; // 30 / pi

/// Engine torque at the shift command at throttle th: the map at the upshift speed's engine
/// speed in the old gear (the schedule moves the upshift speed with the throttle).
static double shift_torque_at(const dct_problem *p, const dct_model *m, double th)
{
    const dct_shift_def *sh = p->shift;
    double v_kmh = dct_interp1(sh->schedule_throttle, sh->schedule_speed_kmh, sh->schedule_throttle_count, th);
    double w_engine = v_kmh / 3.6 / p->vehicle->wheel_radius_m * m->old_gear_ratio;
    return dct_engine_map_torque(p->engine, th, w_engine * RPM_PER_RADPS);
}

/// The lowest throttle whose shift torque reaches `torque` (scan, then bisection): the
/// torque need not be monotone in the throttle (the schedule moves the engine speed), so
/// the first crossing is the answer. NAN when full throttle does not reach it.
static double throttle_for_torque(const dct_problem *p, const dct_model *m, double torque)
{
    enum {
        SCAN = 400
    };
    double lo = 0.0, t_lo = shift_torque_at(p, m, 0.0);
    if (t_lo >= torque) {
        return 0.0;
    }
    for (int i = 1; i <= SCAN; ++i) {
        double hi = (double)i / SCAN, t_hi = shift_torque_at(p, m, hi);
        if (t_hi >= torque) {
            for (int it = 0; it < 60; ++it) {
                double mid = 0.5 * (lo + hi);
                if (shift_torque_at(p, m, mid) >= torque) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return hi;
        }
        lo = hi;
    }
    return NAN;
}

dct_status dct_calib_levels_make(const dct_problem *p, const dct_model *model, dct_calib_level **levels, size_t *count,
                                 char *msg, size_t msg_size)
{
    *levels = NULL;
    *count = 0;
    if (!p->shift || !p->engine || !p->vehicle || !isfinite(model->old_gear_ratio)) {
        snprintf(msg, msg_size, "calibration needs a shift, an engine and a vehicle");
        return DCT_ERR_VALUE;
    }
    const dct_calibration_def *c = &p->calibration;
    size_t n = c->torque_level_count ? c->torque_level_count : 1;
    dct_calib_level *lv = calloc(n, sizeof *lv);
    if (!lv) {
        snprintf(msg, msg_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; ++i) {
        dct_calib_level *l = &lv[i];
        if (c->torque_level_count == 0) {
            // No torque axis in the file: one level, the shift's own throttle.
            l->throttle = p->shift->throttle;
            l->input_torque_nm = shift_torque_at(p, model, l->throttle);
            l->reference = c->reference;
            l->limits = c->limits;
        } else {
            const dct_calibration_level *d = &c->torque_levels[i];
            l->input_torque_nm = d->input_torque_Nm;
            l->throttle = throttle_for_torque(p, model, d->input_torque_Nm);
            l->reference = d->reference;
            l->limits = d->limits;
            char key[96];
            snprintf(key, sizeof key, "calibration.torque_levels[%zu].input_torque_Nm", i);
            if (isnan(l->throttle)) {
                dct_problem_key_message(p, key, NULL, msg, msg_size,
                                        "a torque the engine gives at the upshift: at full throttle it gives "
                                        "%.4g N m there",
                                        shift_torque_at(p, model, 1.0));
                dct_calib_levels_free(lv, n);
                return DCT_ERR_VALUE;
            }
        }
        char err[512];
        l->model = dct_model_create_at_throttle(p, l->throttle, err, sizeof err);
        if (!l->model && c->torque_level_count > 0) {
            char key[96];
            snprintf(key, sizeof key, "calibration.torque_levels[%zu].input_torque_Nm", i);
            dct_problem_key_message(p, key, NULL, msg, msg_size,
                                    "a torque at which the vehicle reaches its upshift (at throttle %.4f: %s)",
                                    l->throttle, err);
            dct_calib_levels_free(lv, n);
            return DCT_ERR_VALUE;
        }
        if (!l->model) {
            snprintf(msg, msg_size, "%s", err);
            dct_calib_levels_free(lv, n);
            return DCT_ERR_VALUE;
        }
    }
    *levels = lv;
    *count = n;
    return DCT_OK;
}

void dct_calib_levels_free(dct_calib_level *levels, size_t count)
{
    for (size_t i = 0; levels && i < count; ++i) {
        dct_model_destroy(levels[i].model);
    }
    free(levels);
}

double dct_calib_reserve_pressure(const dct_problem *p, const dct_model *m, const dct_calib_point *pt,
                                  double input_torque_nm, double factor)
{
    int on = m->on_coming_clutch;
    if (on < 0) {
        return NAN;
    }
    const dct_model_clutch *cl = &m->clutches[on];
    int f = dct_problem_friction_index(p, p->clutches[on].friction);
    dct_friction_params fp;
    if (f < 0 || dct_friction_resolve(&p->frictions[f], pt->stage[0] ? pt->stage : NULL, pt->life_km, &fp) != DCT_OK) {
        return NAN;
    }
    // The capacity the slip controller can reach at its cap: mu at lock-up (the TCU's adapted
    // coefficient, src/control) times the clamp force above the kiss point.
    double capacity_per_bar = fp.peak * dct_friction_mu(&fp, 0.0, NULL) * 1e5 * cl->piston_area_m2 * cl->arm_m;
    return cl->kiss_point_bar + factor * input_torque_nm / capacity_per_bar;
}

double dct_calib_capacity_nm(const dct_problem *p, const dct_model *m, const dct_calib_point *pt, double pressure_bar)
{
    double per_nm = dct_calib_reserve_pressure(p, m, pt, 1.0, 1.0); // kiss + 1 N m / capacity per bar
    int on = m->on_coming_clutch;
    if (!isfinite(per_nm) || on < 0) {
        return NAN;
    }
    double kiss = m->clutches[on].kiss_point_bar;
    return (pressure_bar - kiss) / (per_nm - kiss);
}

void dct_calib_point_at_level(const dct_problem *p, const dct_calib_point *base, unsigned index,
                              const dct_calib_level *level, dct_calib_point *out)
{
    *out = *base;
    out->has_level = true;
    out->level = index;
    out->input_torque_nm = level->input_torque_nm;
    out->throttle = level->throttle;
    out->reference = level->reference;
    out->limits = level->limits;
    out->reserve_pressure_bar =
        dct_calib_reserve_pressure(p, level->model, base, level->input_torque_nm, p->calibration.torque_reserve_factor);
    if (p->calibration.torque_level_count > 0) {
        // Another level is another search: its key and label name the torque (exact decimal).
        char tq[40];
        snprintf(tq, sizeof tq, "%.17g", level->input_torque_nm);
        for (int prec = 1; prec <= 17 && level->input_torque_nm != floor(level->input_torque_nm); ++prec) {
            snprintf(tq, sizeof tq, "%.*g", prec, level->input_torque_nm);
            if (strtod(tq, NULL) == level->input_torque_nm) {
                break;
            }
        }
        snprintf(out->key, sizeof out->key, "%.60s;T%.24sNm", base->key, tq);
        snprintf(out->label, sizeof out->label, "%.60s_T%.24sNm", base->label, tq);
    }
}
