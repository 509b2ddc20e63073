// SPDX-License-Identifier: MIT
/// One simulation run of a compiled model (CVODES, event-driven clutch modes): the run
/// options here, the record it fills in run_record.h.
#ifndef DCTCAL_SIM_H
#define DCTCAL_SIM_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/control.h"
#include "dctcal/effects.h"
#include "dctcal/model.h"
#include "dctcal/run_record.h"
#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// What to simulate. Fill with dct_run_options_default, then set fields.
typedef struct dct_run_options {
    const char *stage;          ///< friction stage name, NULL = first stage
    double life_km;             ///< NAN = use `stage`; else interpolated friction (docs/model.md)
    double rise_rate_bar_per_s; ///< NAN = problem nominal
    double max_pressure_bar;    ///< NAN = problem nominal
    dct_fidelity fidelity;
    dct_friction_mode friction_mode;
    double regularisation_radps; ///< slip scale of the tanh law
    double wall_time_limit_s;    ///< 0 = none
    bool record_trace;           ///< fill result->trace
    bool quad_error_control;     ///< include the energy ledger in error control (tests)
    /// The run's effects on top of the model's (its problem's `effects`): every field set
    /// non-zero here replaces the model's, so a diagnosis candidate refitting an effect the
    /// problem already has replaces it; zero fields keep the model's (docs/effects.md). All
    /// zero = the model's plant as it is. The merged set must pass dct_effects_check.
    dct_effects effects;
    dct_friction_law friction_law; ///< DCT_FRICTION_LAW_COUNT = each friction's own law; else every clutch's
    double damping_scale;          ///< NAN = the problem's solver.damping_scale; else [0.1, 10] (docs/model.md)
    const dct_replay *replay;      ///< borrowed, NULL = the problem's own controller and schedule
    const dct_model *tcu_model;    ///< borrowed: the nominal car the controller is tuned on (same
                                   ///< layout); NULL = the simulated model (synth perturbs the plant)
    /// The piston path from the valve's (applied) pressure to the piston, a first-order stage whose
    /// time constant depends on the direction (fill while the pressure rises, drain while it falls;
    /// docs/blindtest.md). A healthy-car difference the replay does not see, not an effect: the TCU
    /// still reads the valve's pressure. 0 or NAN = off (the piston has the valve's pressure); with
    /// only one of the two set, it acts both ways. Each in [0, 0.1] s.
    double piston_fill_s;
    double piston_release_s; ///< see piston_fill_s
} dct_run_options;

dct_run_options dct_run_options_default(void);

/// Runs one simulation. The model is read only (threads may share it). Returns the
/// status also stored in result->status; on failure result->message says why.
dct_status dct_sim_run(const dct_model *model, const dct_run_options *options, dct_sim_result *result);

#ifdef __cplusplus
}
#endif

#endif
