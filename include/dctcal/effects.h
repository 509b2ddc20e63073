// SPDX-License-Identifier: MIT
/// The library of unmodelled effects (docs/effects.md): names, parameters with their
/// documented ranges, and parsing of `NAME:key=value,...` specifications.
///
/// Each effect is a small physical model inside the one plant (dct_effects below),
/// off by default. `dctcal synth` switches effects on to make "measured" shifts;
/// `dctcal diagnose` fits them as candidates to explain a gap.
#ifndef DCTCAL_EFFECTS_H
#define DCTCAL_EFFECTS_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_EFFECT_MAX_PARAMS 3

/// Effects the nominal model leaves out (docs/effects.md), each switched off at 0. They
/// are parts of the one plant: `dctcal synth` turns them on to make "measured" data and the
/// diagnosis turns them on to close a gap. Typical sizes: ../shared/reference "unmodelled_effect_magnitudes".
typedef struct dct_effects {
    double hydraulic_lag_s;             ///< first-order time constant of the clutch pressure actuators (0 = ideal)
    double hydraulic_dead_time_s;       ///< dead time between the commanded and the applied pressure
    double pressure_overshoot;          ///< fractional overshoot of a pressure step (0..0.5; needs a lag > 0)
    double kiss_offset_bar;             ///< actual kiss point minus the nominal one (every pressure clutch)
    double oncoming_kiss_offset_bar;    ///< ... of the on-coming clutch only (added to kiss_offset_bar)
    double thermal_dmu_per_k;           ///< friction change per kelvin of lining temperature (lumped thermal model)
    double thermal_capacity_j_per_k;    ///< heat capacity of each clutch pack (used with thermal_dmu_per_k)
    double thermal_conductance_w_per_k; ///< heat loss of each pack to the oil at the reference temperature
    double drag_torque_nm;              ///< viscous drag torque of an open (free) clutch at >= 1 rad/s of slip
    double backlash_factor;        ///< every mesh's backlash = factor x its nominal backlash_um; 0 = nominal (factor 1)
    double firing_amplitude_nm;    ///< engine torque pulsation at the firing order (2 per revolution)
    double intervention_delay_s;   ///< lag of the engine torque intervention (first-order)
    double damper_knee_rad;        ///< two-stage torsional damper: twist where the second stage starts
    double damper_stiffness_ratio; ///< second-stage / first-stage stiffness (with damper_knee_rad > 0)
} dct_effects;

/// Which end of a parameter's range makes its effect strong (the blind check draws its cases
/// in the strong half of every range, docs/diagnose.md).
typedef enum dct_effect_strength {
    DCT_STRONG_HIGH,      ///< larger is stronger (a longer lag, a larger drag torque)
    DCT_STRONG_LOW,       ///< smaller is stronger (an earlier damper knee, a smaller heat capacity)
    DCT_STRONG_MAGNITUDE, ///< a signed range: the farther from 0 the stronger, either sign
} dct_effect_strength;

/// One parameter of an effect.
typedef struct dct_effect_param {
    const char *key; ///< e.g. "tau_s"
    const char *unit;
    double min, max;            ///< documented range (also the fitting bounds)
    double typical;             ///< a representative value (reference magnitudes)
    size_t offset;              ///< offsetof(dct_effects, field)
    dct_effect_strength strong; ///< the end of the range where the effect is strong
} dct_effect_param;

/// One effect of the library.
typedef struct dct_effect_info {
    const char *name; ///< e.g. "hydraulic_lag"
    const char *summary;
    bool candidate; ///< offered to the diagnosis (false: kept outside the library for blind tests)
    unsigned param_count;
    dct_effect_param params[DCT_EFFECT_MAX_PARAMS];
    /// Acts only through the engine torque, so a recording's engine-torque column, which the
    /// diagnosis replays, already holds it: not a candidate then, and never a blind-test case.
    bool acts_through_engine_torque;
    /// The family a verdict is scored by (docs/effects.md): effects that act alike and that a
    /// calibrator fixes alike share one (hydraulic_lag and pressure_overshoot: "hydraulic").
    const char *family;
} dct_effect_info;

/// Number of effects in the library (candidates and hidden ones).
size_t dct_effect_count(void);
/// Effect i (static storage).
const dct_effect_info *dct_effect_at(size_t i);
/// Effect by name, or NULL.
const dct_effect_info *dct_effect_find(const char *name);
/// The family of an effect, of the diagnosis's `sensor_delay` or the recording's `sensor_offset`
/// ("sensor delay"); any other name (none, unknown) is its own family.
const char *dct_effect_family(const char *name);

/// A sensor time offset of one recorded channel (applied by synth to the recording only).
typedef struct dct_sensor_offset {
    char channel[64]; ///< measured-format column, e.g. "even_hub_speed_rpm"; "" = none
    double offset_s;  ///< the channel lags the others by this much (s)
} dct_sensor_offset;

/// Applies a specification "NAME" or "NAME:key=value,key=value" to fx (and so for
/// "sensor_offset"). Unlisted keys keep their typical value. DCT_ERR_REFERENCE for an
/// unknown effect or key, DCT_ERR_VALUE for a malformed or out-of-range value; the
/// message names the effect, key, value and range.
dct_status dct_effects_apply_spec(const char *spec, dct_effects *fx, dct_sensor_offset *so, char *err, size_t err_size);

/// Sets parameter p of effect e to value v in fx (no range check).
void dct_effect_set(const dct_effect_info *e, unsigned p, double v, dct_effects *fx);
/// Reads parameter p of effect e from fx.
double dct_effect_get(const dct_effect_info *e, unsigned p, const dct_effects *fx);

/// Switches effect e on in fx with its parameters values[0..e->param_count) (no range check)
/// and the plant settings it needs besides them (thermal_friction: the pack's conductance to
/// the oil), exactly as dct_effects_apply_spec does: a problem file's `effects` section and
/// `--effect` build the same bits.
void dct_effect_switch_on(const dct_effect_info *e, const double *values, dct_effects *fx);

/// Whether a problem file's `effects` section lists effect e for fx (docs/effects.md): some
/// parameter is non-zero and every parameter lies in its documented range. Two effects that
/// share a field (hydraulic_lag and pressure_overshoot share the lag) may both be listed; the
/// loader accepts them with equal values. To print a section: for each dct_effect_at(i) with
/// dct_effect_active, its name and each params[p].key with dct_effect_get (%.17g).
bool dct_effect_active(const dct_effect_info *e, const dct_effects *fx);

/// DCT_OK when the active effects of fx (dct_effect_active), switched on in a zero set in
/// table order, give fx back bit for bit: a problem file written from them loads to fx.
/// DCT_ERR_VALUE otherwise (a field no listed effect sets, e.g. a lag outside every range
/// that uses it); the message names the field's effect and value.
dct_status dct_effects_listable(const dct_effects *fx, char *err, size_t err_size);

/// The plant of a run: every field of `over` that is non-zero replaces the field of `base`
/// (the model's effects, then the run's on top; docs/effects.md "Effects in a problem file").
dct_effects dct_effects_overlay(const dct_effects *base, const dct_effects *over);

/// The checks a set of effects passes before it is simulated (--effect, a problem file's
/// `effects`, or both merged): every field finite; a non-zero parameter within the range of
/// some effect that uses its field; an effect with a non-zero parameter has every parameter
/// whose range excludes 0 non-zero (pressure_overshoot needs a lag, thermal_friction a heat
/// capacity). DCT_ERR_VALUE with a message naming effect, key, value and range.
dct_status dct_effects_check(const dct_effects *fx, char *err, size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
