// SPDX-License-Identifier: MIT
/// The effect library: one table row per effect, its parameters and documented ranges
/// (ranges from ../shared/reference/sedan-dct6.json "unmodelled_effect_magnitudes" where given).
#include "dctcal/effects.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

// The last argument is the end of the range where the effect is strong: HIGH, LOW or MAGNITUDE.
#define P(key, unit, lo, hi, typ, field, strong) {key, unit, lo, hi, typ, offsetof(dct_effects, field), DCT_STRONG_##strong}

static const dct_effect_info effects[] = {
    {"hydraulic_lag", "first-order lag and dead time between commanded and applied clutch pressure", true, 2,
     {P("tau_s", "s", 0.005, 0.06, 0.025, hydraulic_lag_s, HIGH), P("dead_time_s", "s", 0.0, 0.03, 0.01, hydraulic_dead_time_s, HIGH)}},
    {"pressure_overshoot", "underdamped actuator: fractional overshoot of a pressure step", true, 2,
     {P("fraction", "-", 0.02, 0.3, 0.1, pressure_overshoot, HIGH), P("tau_s", "s", 0.003, 0.04, 0.01, hydraulic_lag_s, HIGH)}},
    {"kiss_offset", "actual kiss point differs from the nominal one", true, 1,
     {P("bar", "bar", -0.6, 0.6, 0.3, kiss_offset_bar, MAGNITUDE)}},
    // A more negative dmu/dT, and a smaller heat capacity (the pack heats faster), are the strong ends.
    {"thermal_friction", "friction falls as the pack heats (lumped thermal model)", true, 2,
     {P("dmu_per_k", "1/K", -0.003, 0.0, -0.0003, thermal_dmu_per_k, LOW),
      P("capacity_j_per_k", "J/K", 100.0, 2000.0, 400.0, thermal_capacity_j_per_k, LOW)}},
    {"clutch_drag", "viscous drag torque of the open clutch", true, 1, {P("torque_nm", "N m", 0.5, 25.0, 5.0, drag_torque_nm, HIGH)}},
    {"gear_backlash", "backlash of every gear mesh (smoothed dead zone)", true, 1, {P("deg", "deg", 0.05, 1.5, 0.5, backlash_deg, HIGH)}},
    {"firing_pulsation", "engine torque pulsation at the firing order (2 per revolution)", true, 1,
     {P("amplitude_nm", "N m", 2.0, 80.0, 25.0, firing_amplitude_nm, HIGH)}},
    {"intervention_delay", "the engine torque intervention acts late (first-order lag)", true, 1,
     {P("s", "s", 0.005, 0.15, 0.05, intervention_delay_s, HIGH)}},
    // Kept outside the diagnosis's candidate library: the blind test's "unknown" effect. An
    // earlier knee is the strong end: the stiff stage then acts over more of the twist.
    {"damper_two_stage", "two-stage torsional damper: stiffer beyond a knee", false, 2,
     {P("knee_rad", "rad", 0.02, 0.12, 0.08, damper_knee_rad, LOW), P("stiffness_ratio", "-", 1.5, 6.0, 3.0, damper_stiffness_ratio, HIGH)}},
};

size_t dct_effect_count(void)
{
    return sizeof effects / sizeof effects[0];
}

const dct_effect_info *dct_effect_at(size_t i)
{
    return i < dct_effect_count() ? &effects[i] : NULL;
}

const dct_effect_info *dct_effect_find(const char *name)
{
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        if (strcmp(effects[i].name, name) == 0) {
            return &effects[i];
        }
    }
    return NULL;
}

void dct_effect_set(const dct_effect_info *e, unsigned p, double v, dct_effects *fx)
{
    memcpy((char *)fx + e->params[p].offset, &v, sizeof v);
}

double dct_effect_get(const dct_effect_info *e, unsigned p, const dct_effects *fx)
{
    double v;
    memcpy(&v, (const char *)fx + e->params[p].offset, sizeof v);
    return v;
}

/// Extra plant settings an effect needs besides its own parameters.
static void effect_defaults(const dct_effect_info *e, dct_effects *fx)
{
    if (strcmp(e->name, "thermal_friction") == 0 && fx->thermal_conductance_w_per_k <= 0.0) {
        fx->thermal_conductance_w_per_k = 20.0; // pack to oil, W/K
    }
}

dct_status dct_effects_apply_spec(const char *spec, dct_effects *fx, dct_sensor_offset *so, char *err, size_t err_size)
{
    char buf[512];
    if (strlen(spec) >= sizeof buf) {
        snprintf(err, err_size, "effect specification too long");
        return DCT_ERR_VALUE;
    }
    strcpy(buf, spec);
    char *colon = strchr(buf, ':');
    if (colon) {
        *colon = '\0';
    }
    const char *name = buf;
    if (strcmp(name, "sensor_offset") == 0) {
        // sensor_offset:channel=even_hub_speed_rpm,s=0.01
        if (!so) {
            snprintf(err, err_size, "sensor_offset applies to recordings only (dctcal synth)");
            return DCT_ERR_VALUE;
        }
        snprintf(so->channel, sizeof so->channel, "even_hub_speed_rpm");
        so->offset_s = 0.005;
        for (char *kv = colon ? strtok(colon + 1, ",") : NULL; kv; kv = strtok(NULL, ",")) {
            char *eq = strchr(kv, '=');
            if (!eq) {
                snprintf(err, err_size, "effect sensor_offset: '%s': expected key=value", kv);
                return DCT_ERR_VALUE;
            }
            *eq = '\0';
            if (strcmp(kv, "channel") == 0) {
                snprintf(so->channel, sizeof so->channel, "%s", eq + 1);
            } else if (strcmp(kv, "s") == 0) {
                char *end;
                so->offset_s = strtod(eq + 1, &end);
                if (*end || !isfinite(so->offset_s) || fabs(so->offset_s) > 0.05) {
                    snprintf(err, err_size, "effect sensor_offset: s=%s: expected a number in [-0.05, 0.05] s", eq + 1);
                    return DCT_ERR_VALUE;
                }
            } else {
                snprintf(err, err_size, "effect sensor_offset has no key '%s' (keys: channel, s)", kv);
                return DCT_ERR_REFERENCE;
            }
        }
        return DCT_OK;
    }
    const dct_effect_info *e = dct_effect_find(name);
    if (!e) {
        snprintf(err, err_size, "unknown effect '%s' (see docs/effects.md)", name);
        return DCT_ERR_REFERENCE;
    }
    for (unsigned p = 0; p < e->param_count; ++p) {
        dct_effect_set(e, p, e->params[p].typical, fx);
    }
    effect_defaults(e, fx);
    for (char *kv = colon ? strtok(colon + 1, ",") : NULL; kv; kv = strtok(NULL, ",")) {
        char *eq = strchr(kv, '=');
        if (!eq) {
            snprintf(err, err_size, "effect %s: '%s': expected key=value", e->name, kv);
            return DCT_ERR_VALUE;
        }
        *eq = '\0';
        unsigned p = 0;
        while (p < e->param_count && strcmp(e->params[p].key, kv) != 0) {
            ++p;
        }
        if (p == e->param_count) {
            snprintf(err, err_size, "effect %s has no key '%s'", e->name, kv);
            return DCT_ERR_REFERENCE;
        }
        char *end;
        double v = strtod(eq + 1, &end);
        const dct_effect_param *pp = &e->params[p];
        if (*end || !isfinite(v) || v < pp->min || v > pp->max) {
            snprintf(err, err_size, "effect %s: %s=%s: expected a number in [%g, %g] %s", e->name, kv, eq + 1, pp->min,
                     pp->max, pp->unit);
            return DCT_ERR_VALUE;
        }
        dct_effect_set(e, p, v, fx);
    }
    return DCT_OK;
}
