// SPDX-License-Identifier: MIT
/// The effect library: one table row per effect, its parameters and documented ranges
/// (ranges from ../shared/reference/sedan-dct6.json "unmodelled_effect_magnitudes" where given).
#include "dctcal/effects.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/decimal.h"

// The last argument is the end of the range where the effect is strong: HIGH, LOW or MAGNITUDE.
// A row ends with acts_through_engine_torque and the family (effects.h).
#define P(key, unit, lo, hi, typ, field, strong)                                                                       \
    {                                                                                                                  \
        key, unit, lo, hi, typ, offsetof(dct_effects, field), DCT_STRONG_##strong                                      \
    }

static const dct_effect_info effects[] = {
    {"hydraulic_lag",
     "first-order lag and dead time between commanded and applied clutch pressure",
     true,
     2,
     {P("tau_s", "s", 0.005, 0.06, 0.025, hydraulic_lag_s, HIGH),
      P("dead_time_s", "s", 0.0, 0.03, 0.01, hydraulic_dead_time_s, HIGH)},
     false,
     "hydraulic"},
    {"pressure_overshoot",
     "underdamped actuator: fractional overshoot of a pressure step",
     true,
     2,
     {P("fraction", "-", 0.02, 0.3, 0.1, pressure_overshoot, HIGH),
      P("tau_s", "s", 0.003, 0.04, 0.01, hydraulic_lag_s, HIGH)},
     false,
     "hydraulic"},
    {"kiss_offset",
     "actual kiss point differs from the nominal one",
     true,
     1,
     {P("bar", "bar", -0.6, 0.6, 0.3, kiss_offset_bar, MAGNITUDE)},
     false,
     "kiss point"},
    // Kiss points are adapted per clutch: the on-coming clutch's alone moves the handover.
    {"oncoming_kiss_offset",
     "the on-coming clutch's actual kiss point differs from the nominal one",
     true,
     1,
     {P("bar", "bar", -0.6, 0.6, 0.3, oncoming_kiss_offset_bar, MAGNITUDE)},
     false,
     "kiss point"},
    // A more negative dmu/dT, and a smaller heat capacity (the pack heats faster), are the strong ends.
    {"thermal_friction",
     "friction falls as the pack heats (lumped thermal model)",
     true,
     2,
     {P("dmu_per_k", "1/K", -0.003, 0.0, -0.0003, thermal_dmu_per_k, LOW),
      P("capacity_j_per_k", "J/K", 100.0, 2000.0, 400.0, thermal_capacity_j_per_k, LOW)},
     false,
     "thermal friction"},
    {"clutch_drag",
     "viscous drag torque of the open clutch",
     true,
     1,
     {P("torque_nm", "N m", 0.5, 25.0, 5.0, drag_torque_nm, HIGH)},
     false,
     "drag"},
    // A factor on the problem's nominal lash (meshes[].backlash_um): the hypothesis reads "lash
    // differs from nominal". 0.1 is the low end: a gear pair needs lash to run (oil film, heat).
    {"gear_backlash",
     "every mesh's backlash differs from its nominal backlash_um by a factor",
     true,
     1,
     {P("factor", "-", 0.1, 3.0, 2.0, backlash_factor, HIGH)},
     false,
     "backlash"},
    {"firing_pulsation",
     "engine torque pulsation at the firing order (2 per revolution)",
     true,
     1,
     {P("amplitude_nm", "N m", 2.0, 80.0, 25.0, firing_amplitude_nm, HIGH)},
     false,
     "firing pulsation"},
    {"intervention_delay",
     "the engine torque intervention acts late (first-order lag)",
     true,
     1,
     {P("s", "s", 0.005, 0.15, 0.05, intervention_delay_s, HIGH)},
     true,
     "engine intervention"},
    // Kept outside the diagnosis's candidate library: the blind test's "unknown" effect. An
    // earlier knee is the strong end: the stiff stage then acts over more of the twist.
    {"damper_two_stage",
     "two-stage torsional damper: stiffer beyond a knee",
     false,
     2,
     {P("knee_rad", "rad", 0.02, 0.12, 0.08, damper_knee_rad, LOW),
      P("stiffness_ratio", "-", 1.5, 6.0, 3.0, damper_stiffness_ratio, HIGH)},
     false,
     "torsional damper"},
};

size_t dct_effect_count(void)
{
    return sizeof effects / sizeof effects[0];
}

const dct_effect_info *dct_effect_at(size_t i)
{
    return i < dct_effect_count() ? &effects[i] : NULL;
}

const char *dct_effect_family(const char *name)
{
    const dct_effect_info *e = dct_effect_find(name);
    if (e) return e->family;
    // The diagnosis's sensor hypothesis and the recording's sensor effect (not in the table).
    if (strcmp(name, "sensor_delay") == 0 || strcmp(name, "sensor_offset") == 0) return "sensor delay";
    return name;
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

/// A parameter value: the problem file's strict decimal grammar (decimal.h), finite.
static bool parse_value(const char *text, double *out)
{
    size_t len = strlen(text);
    if (!dct_decimal_syntax_ok(text, len)) {
        return false;
    }
    char *end = NULL;
    double v = strtod(text, &end);
    if (end != text + len || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

/// The recorded channels a sensor offset can delay (docs/measured-format.md).
static bool is_recorded_channel(const char *name)
{
    static const char *const channels[] = {"engine_speed_rpm",       "drum_speed_rpm",       "odd_hub_speed_rpm",
                                           "even_hub_speed_rpm",     "odd_pressure_cmd_bar", "even_pressure_cmd_bar",
                                           "output_shaft_speed_rpm", "vehicle_speed_kmh",    "odd_pressure_bar",
                                           "even_pressure_bar",      "engine_torque_Nm"};
    for (size_t i = 0; i < sizeof channels / sizeof channels[0]; ++i) {
        if (strcmp(channels[i], name) == 0) {
            return true;
        }
    }
    return false;
}

/// The next "key=value" item of a parameter list, cut in place at ','; NULL at the end.
/// *list advances past the item. An empty item (",," or a trailing ',') is an error.
static char *next_item(char **list, bool *empty)
{
    if (*list == NULL) {
        return NULL;
    }
    char *item = *list;
    char *comma = strchr(item, ',');
    if (comma) {
        *comma = '\0';
        *list = comma + 1;
    } else {
        *list = NULL;
    }
    *empty = item[0] == '\0';
    return item;
}

/// The parameter list after "NAME:", or NULL without one: "NAME:" with nothing after the
/// colon is an error (a typo would otherwise leave every parameter at its typical value).
static dct_status param_list(char *colon, const char *name, char **list, char *err, size_t err_size)
{
    *list = colon ? colon + 1 : NULL;
    if (colon && colon[1] == '\0') {
        snprintf(err, err_size, "effect %s: empty parameter list after ':': expected key=value,... or no ':'", name);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

/// A key given twice in one spec is refused: last-wins would hide the first value.
static dct_status check_once(unsigned *seen, unsigned index, const char *name, const char *key, char *err,
                             size_t err_size)
{
    if (*seen & (1u << index)) {
        snprintf(err, err_size, "effect %s: key '%.80s' given twice: expected each key at most once", name, key);
        return DCT_ERR_VALUE;
    }
    *seen |= 1u << index;
    return DCT_OK;
}

/// An empty item of a parameter list.
static dct_status empty_item(const char *name, char *err, size_t err_size)
{
    snprintf(err, err_size, "effect %s: empty item in the parameter list: expected key=value,...", name);
    return DCT_ERR_VALUE;
}

static dct_status apply_sensor_offset(char *colon, dct_sensor_offset *so, char *err, size_t err_size)
{
    // sensor_offset:channel=even_hub_speed_rpm,s=0.01
    if (!so) {
        snprintf(err, err_size, "sensor_offset applies to recordings only (dctcal synth)");
        return DCT_ERR_VALUE;
    }
    snprintf(so->channel, sizeof so->channel, "even_hub_speed_rpm");
    so->offset_s = 0.005;
    char *list = NULL;
    bool empty = false;
    unsigned seen = 0;
    dct_status st = param_list(colon, "sensor_offset", &list, err, err_size);
    if (st != DCT_OK) {
        return st;
    }
    for (char *kv = next_item(&list, &empty); kv; kv = next_item(&list, &empty)) {
        if (empty) {
            return empty_item("sensor_offset", err, err_size);
        }
        char *eq = strchr(kv, '=');
        if (!eq) {
            snprintf(err, err_size, "effect sensor_offset: '%s': expected key=value", kv);
            return DCT_ERR_VALUE;
        }
        *eq = '\0';
        bool is_channel = strcmp(kv, "channel") == 0;
        if ((is_channel || strcmp(kv, "s") == 0) &&
            (st = check_once(&seen, is_channel ? 0u : 1u, "sensor_offset", kv, err, err_size)) != DCT_OK) {
            return st;
        }
        if (is_channel) {
            if (!is_recorded_channel(eq + 1)) {
                snprintf(err, err_size,
                         "effect sensor_offset: channel=%.80s: expected a recorded column of "
                         "docs/measured-format.md other than time_s (e.g. even_hub_speed_rpm)",
                         eq + 1);
                return DCT_ERR_VALUE;
            }
            snprintf(so->channel, sizeof so->channel, "%s", eq + 1);
        } else if (strcmp(kv, "s") == 0) {
            if (!parse_value(eq + 1, &so->offset_s) || fabs(so->offset_s) > 0.05) {
                snprintf(err, err_size, "effect sensor_offset: s=%.80s: expected a number in [-0.05, 0.05] s", eq + 1);
                return DCT_ERR_VALUE;
            }
        } else {
            snprintf(err, err_size, "effect sensor_offset has no key '%.80s' (keys: channel, s)", kv);
            return DCT_ERR_REFERENCE;
        }
    }
    return DCT_OK;
}

/// Applies a spec held in a writable buffer (cut in place by strtok_r).
static dct_status apply_spec(char *buf, dct_effects *fx, dct_sensor_offset *so, char *err, size_t err_size)
{
    char *colon = strchr(buf, ':');
    if (colon) {
        *colon = '\0';
    }
    const char *name = buf;
    if (strcmp(name, "sensor_offset") == 0) {
        return apply_sensor_offset(colon, so, err, err_size);
    }
    const dct_effect_info *e = dct_effect_find(name);
    if (!e) {
        snprintf(err, err_size, "unknown effect '%.80s' (see docs/effects.md)", name);
        return DCT_ERR_REFERENCE;
    }
    for (unsigned p = 0; p < e->param_count; ++p) {
        dct_effect_set(e, p, e->params[p].typical, fx);
    }
    effect_defaults(e, fx);
    char *list = NULL;
    bool empty = false;
    unsigned seen = 0;
    dct_status st = param_list(colon, e->name, &list, err, err_size);
    if (st != DCT_OK) {
        return st;
    }
    for (char *kv = next_item(&list, &empty); kv; kv = next_item(&list, &empty)) {
        if (empty) {
            return empty_item(e->name, err, err_size);
        }
        char *eq = strchr(kv, '=');
        if (!eq) {
            snprintf(err, err_size, "effect %s: '%.80s': expected key=value", e->name, kv);
            return DCT_ERR_VALUE;
        }
        *eq = '\0';
        unsigned p = 0;
        while (p < e->param_count && strcmp(e->params[p].key, kv) != 0) {
            ++p;
        }
        if (p == e->param_count) {
            snprintf(err, err_size, "effect %s has no key '%.80s'", e->name, kv);
            return DCT_ERR_REFERENCE;
        }
        if ((st = check_once(&seen, p, e->name, kv, err, err_size)) != DCT_OK) {
            return st;
        }
        double v = 0.0;
        const dct_effect_param *pp = &e->params[p];
        if (!parse_value(eq + 1, &v) || v < pp->min || v > pp->max) {
            snprintf(err, err_size, "effect %s: %s=%.80s: expected a decimal number in [%g, %g] %s", e->name, kv,
                     eq + 1, pp->min, pp->max, pp->unit);
            return DCT_ERR_VALUE;
        }
        dct_effect_set(e, p, v, fx);
    }
    return DCT_OK;
}

dct_status dct_effects_apply_spec(const char *spec, dct_effects *fx, dct_sensor_offset *so, char *err, size_t err_size)
{
    // A copy to cut in place, as long as the spec is (no length limit).
    char *buf = malloc(strlen(spec) + 1);
    if (!buf) {
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    strcpy(buf, spec);
    dct_status st = apply_spec(buf, fx, so, err, err_size);
    free(buf);
    return st;
}
void dct_effect_switch_on(const dct_effect_info *e, const double *values, dct_effects *fx)
{
    for (unsigned p = 0; p < e->param_count; ++p) {
        dct_effect_set(e, p, values[p], fx);
    }
    effect_defaults(e, fx);
}

bool dct_effect_active(const dct_effect_info *e, const dct_effects *fx)
{
    bool any = false;
    for (unsigned p = 0; p < e->param_count; ++p) {
        double v = dct_effect_get(e, p, fx);
        if (!(v >= e->params[p].min && v <= e->params[p].max)) {
            return false;
        }
        any = any || v != 0.0;
    }
    return any;
}

// dct_effects is a flat record of doubles: the overlay and the checks walk it field by field.
enum {
    EFFECT_FIELDS = sizeof(dct_effects) / sizeof(double)
};
_Static_assert(sizeof(dct_effects) == EFFECT_FIELDS * sizeof(double), "dct_effects holds doubles only");

static double field_at(const dct_effects *fx, size_t k)
{
    double v;
    memcpy(&v, (const char *)fx + k * sizeof v, sizeof v);
    return v;
}

/// The first parameter of the library stored in field k (its effect in *effect), or NULL.
static const dct_effect_param *param_of_field(size_t k, const dct_effect_info **effect)
{
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        for (unsigned p = 0; p < effects[i].param_count; ++p) {
            if (effects[i].params[p].offset == k * sizeof(double)) {
                *effect = &effects[i];
                return &effects[i].params[p];
            }
        }
    }
    return NULL;
}

/// Whether v lies in the range of some parameter stored in field k.
static bool in_some_range(size_t k, double v)
{
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        for (unsigned p = 0; p < effects[i].param_count; ++p) {
            const dct_effect_param *pp = &effects[i].params[p];
            if (pp->offset == k * sizeof(double) && v >= pp->min && v <= pp->max) {
                return true;
            }
        }
    }
    return false;
}

/// "effect E: key=V": the field's first parameter, or the companion that no key sets.
static void name_field(size_t k, double v, char *out, size_t out_size)
{
    const dct_effect_info *e = NULL;
    const dct_effect_param *pp = param_of_field(k, &e);
    if (pp) {
        snprintf(out, out_size, "effect %s: %s=%.17g", e->name, pp->key, v);
    } else {
        snprintf(out, out_size, "effect field %zu (no key; thermal_friction's conductance to the oil)=%.17g", k, v);
    }
}

dct_status dct_effects_listable(const dct_effects *fx, char *err, size_t err_size)
{
    dct_effects back = {0};
    double values[DCT_EFFECT_MAX_PARAMS];
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        if (dct_effect_active(&effects[i], fx)) {
            for (unsigned p = 0; p < effects[i].param_count; ++p) {
                values[p] = dct_effect_get(&effects[i], p, fx);
            }
            dct_effect_switch_on(&effects[i], values, &back);
        }
    }
    for (size_t k = 0; k < EFFECT_FIELDS; ++k) {
        double a = field_at(fx, k), b = field_at(&back, k);
        if (memcmp(&a, &b, sizeof a) != 0) {
            char what[160];
            name_field(k, a, what, sizeof what);
            snprintf(err, err_size, "%s: no effect of a problem file's effects section sets it so (read back %.17g)",
                     what, b);
            return DCT_ERR_VALUE;
        }
    }
    return DCT_OK;
}

dct_effects dct_effects_overlay(const dct_effects *base, const dct_effects *over)
{
    dct_effects out = *base;
    for (size_t k = 0; k < EFFECT_FIELDS; ++k) {
        double v = field_at(over, k);
        if (v != 0.0) {
            memcpy((char *)&out + k * sizeof v, &v, sizeof v);
        }
    }
    return out;
}

/// Whether a key has a unit to print after its range ("-": dimensionless).
static bool has_unit(const dct_effect_param *pp)
{
    return strcmp(pp->unit, "-") != 0;
}

/// How many parameters of the library are stored in field k.
static unsigned field_users(size_t k)
{
    unsigned n = 0;
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        for (unsigned p = 0; p < effects[i].param_count; ++p) {
            n += effects[i].params[p].offset == k * sizeof(double);
        }
    }
    return n;
}

/// An effect switched on by a parameter of its own (not one it shares: hydraulic_lag's lag
/// alone does not switch pressure_overshoot on) needs every parameter whose range excludes 0
/// (a lag for the overshoot or the dead time, a heat capacity for the thermal model).
static dct_status check_companions(const dct_effect_info *e, const dct_effects *fx, char *err, size_t err_size)
{
    unsigned on = e->param_count;
    for (unsigned p = 0; p < e->param_count && on == e->param_count; ++p) {
        bool own = field_users(e->params[p].offset / sizeof(double)) == 1;
        on = own && dct_effect_get(e, p, fx) != 0.0 ? p : on;
    }
    for (unsigned p = 0; on < e->param_count && p < e->param_count; ++p) {
        const dct_effect_param *pp = &e->params[p];
        if ((pp->min > 0.0 || pp->max < 0.0) && dct_effect_get(e, p, fx) == 0.0) {
            snprintf(err, err_size, "effect %s: %s=%.17g needs %s in [%g, %g]%s%s (it is 0)", e->name,
                     e->params[on].key, dct_effect_get(e, on, fx), pp->key, pp->min, pp->max, has_unit(pp) ? " " : "",
                     has_unit(pp) ? pp->unit : "");
            return DCT_ERR_VALUE;
        }
    }
    return DCT_OK;
}

dct_status dct_effects_check(const dct_effects *fx, char *err, size_t err_size)
{
    for (size_t k = 0; k < EFFECT_FIELDS; ++k) {
        double v = field_at(fx, k);
        const dct_effect_info *e = NULL;
        const dct_effect_param *pp = param_of_field(k, &e);
        bool ok = isfinite(v) && (v == 0.0 || (pp ? in_some_range(k, v) : v > 0.0));
        if (!ok) {
            char what[160];
            name_field(k, v, what, sizeof what);
            if (pp) {
                snprintf(err, err_size, "%s: expected a number in [%g, %g]%s%s (docs/effects.md)", what, pp->min,
                         pp->max, has_unit(pp) ? " " : "", has_unit(pp) ? pp->unit : "");
            } else {
                snprintf(err, err_size, "%s: expected a finite number >= 0", what);
            }
            return DCT_ERR_VALUE;
        }
    }
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        dct_status st = check_companions(&effects[i], fx, err, err_size);
        if (st != DCT_OK) {
            return st;
        }
    }
    return DCT_OK;
}
