// SPDX-License-Identifier: MIT
/// Synthetic "measured" shifts (docs/measured-format.md): the plant with effects switched
/// on, optionally perturbed, simulated at full fidelity, then recorded like a vehicle data
/// recorder (anti-alias filter, sampling, noise, a sensor time offset) and written in the
/// measured-shift format with its sidecar, plus the injected truth in a separate file.
#ifndef DCTCAL_SYNTH_H
#define DCTCAL_SYNTH_H

#include <stdint.h>

#include "dctcal/effects.h"
#include "dctcal/problem.h"
#include "dctcal/sim.h"
#include "dctcal/variant.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dct_synth_def {
    const char *stage;          ///< life stage (NULL = first)
    double life_km;             ///< life position in km (NAN = use stage): the life law's friction
    double rise_rate_bar_per_s; ///< NAN = problem nominal
    double max_pressure_bar;    ///< NAN = problem nominal
    dct_effects effects;        ///< injected effects
    dct_sensor_offset sensor_offset;
    double noise_rpm;        ///< standard deviation of the speed-sensor noise, rpm
    double sample_hz;        ///< recorder sample rate
    double perturb_fraction; ///< inertias and stiffnesses scaled by 1 + U(-f, f) (0 = none)
    uint64_t seed;
    dct_fidelity fidelity;     ///< of the plant that makes the data (default full)
    dct_shift_control control; ///< the TCU's shift control (DCT_SHIFT_CONTROL_COUNT = the problem's shift.control)
    const char *effect_names;  ///< for the truth file: the specs as given (may be NULL)
    /// Borrowed: the foreign plant variant that makes the data (docs/blindtest.md); NULL = the own
    /// plant. Made for this problem (dct_plant_variant_draw); excludes perturb_fraction > 0.
    const dct_plant_variant *variant;
} dct_synth_def;

/// Defaults: nominal controls, no effects, 2 rpm noise, 500 Hz, no perturbation, seed 1, full
/// fidelity, the problem's shift control.
dct_synth_def dct_synth_def_default(void);

/// Writes PREFIX.csv, PREFIX.json (sidecar) and PREFIX.truth.json. The problem is copied
/// internally when perturbed; `problem_path` is reloaded for that. All-or-nothing per file.
/// With a variant the truth file also holds "plant" (its seed and every drawn value) and
/// "shift" (the run's command, inertia-phase start and synchronisation times). DCT_ERR_VALUE
/// for a variant together with perturb_fraction > 0, or one made for another layout.
dct_status dct_synth_write(const char *problem_path, const dct_synth_def *def, const char *prefix, char *err,
                           size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
