// SPDX-License-Identifier: MIT
/// Sim-to-real gap diagnosis (docs/diagnose.md): where the simulation departs from measured
/// shifts, which unmodelled effect of the library explains it, and how far the gap shrinks
/// on held-out shifts once that effect is added.
#ifndef DCTCAL_DIAGNOSE_H
#define DCTCAL_DIAGNOSE_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/effects.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_DIAG_CHANNELS       6 ///< engine, drum, odd hub, even hub, output shaft, vehicle speed
#define DCT_DIAG_PHASES         4 ///< before, torque, inertia, after
#define DCT_DIAG_BANDS          3 ///< shuffle, firing order, high frequency
#define DCT_DIAG_MAX_CANDIDATES 16
#define DCT_DIAG_MAX_FOLDS      8  ///< cross-validation folds: one per shift up to this many, then shifts share folds
#define DCT_DIAG_NUISANCE       12 ///< nuisance parameters (docs/diagnose.md "Nuisance parameters")

/// Static names of channels (measured-format columns), phases and bands.
const char *dct_diag_channel_name(int c);
const char *dct_diag_phase_name(int p);
const char *dct_diag_band_name(int b);

/// The re-fits `dctcal diagnose` and `dctcal blindtest` make unless `--refit` says otherwise:
/// on dev1 and on the foreign-plant blind check they name more effects right and none wrong
/// that the linearised joint fit named right (docs/diagnose.md "Re-fitted joint fit").
#define DCT_DIAG_CLI_REFIT 3u

/// Settings. Fill with dct_diag_def_default().
typedef struct dct_diag_def {
    dct_fidelity fidelity;    ///< of the model the diagnosis simulates (default fast)
    unsigned fit_evaluations; ///< the nuisance fit's simulations per shift (default 48: 4 Gauss-Newton steps of 12)
    double min_effect_share;  ///< an effect must remove this share of the nuisance-only held-out gap (default 0.25)
    double significance;      ///< one-sided level of the held-out test an effect must pass (default 0.05)
    double same_class_cosine; ///< two candidates whose gap signatures align this well are one class
    unsigned threads;         ///< simulations run in parallel (default 2)
    /// When the nuisance-only point is bent, the nuisance of this many effects (those that fit
    /// best at the nominal plant) is fitted again with the effect on (docs/diagnose.md "Re-fitted
    /// joint fit"). Default 0: off, as `dctcal recalibrate` runs it; `diagnose` and `blindtest`
    /// default to DCT_DIAG_CLI_REFIT.
    unsigned refit_effects;
    /// The problem the model was compiled from (borrowed; changed and restored under a lock to
    /// compile the nuisance models). NULL: only the nuisance parameters the replay realises
    /// (engine torque, damping, vehicle-speed gain) are fitted.
    dct_problem *problem;
    /// Called (from any thread, one call at a time) as the run advances: `done` of `total`
    /// steps (the replay check, the nuisance fit, each candidate, the held-out scoring); `what`
    /// names the step. NULL (the default): no progress.
    void (*progress)(void *user, const char *what, unsigned done, unsigned total);
    void *progress_user;
} dct_diag_def;

dct_diag_def dct_diag_def_default(void);

/// Per shift, per phase and channel statistics of a residual (simulation - measurement).
typedef struct dct_diag_stats {
    double rms[DCT_DIAG_PHASES][DCT_DIAG_CHANNELS]; ///< after aligning the phase events, channel units
    double rms_unaligned[DCT_DIAG_PHASES][DCT_DIAG_CHANNELS];
    double band_energy[DCT_DIAG_BANDS][DCT_DIAG_CHANNELS];        ///< mean square of the band-passed residual
    double band_amplitude_gap[DCT_DIAG_BANDS][DCT_DIAG_CHANNELS]; ///< |RMS(sim band) - RMS(measured band)|
    double event_error_s[DCT_DIAG_PHASES];                        ///< sim - measured start time of each phase
    double shift_time_error_s;                                    ///< sim - measured shift time
    double noise[DCT_DIAG_CHANNELS];                              ///< noise estimate of each measured channel
    double normalised_gap;                                        ///< sqrt(mean over channels/phases of (rms/noise)^2)
    double twist_gap;   ///< RMS residual of engine - drum speed from the command on / its noise
    bool measured_sync; ///< the measured shift synchronises before its record ends (else no shift-time error)
    bool flagged[DCT_DIAG_PHASES][DCT_DIAG_CHANNELS]; ///< above what noise alone gives
} dct_diag_stats;

/// Name of nuisance parameter i (diagnosis.json's keys), NULL out of range.
const char *dct_diag_nuisance_name(int i);
/// Factor of nuisance parameter i at normalised value u (exp(u ln h)).
double dct_diag_nuisance_factor(int i, double u);

/// One hypothesis's outcome: none (the nuisance parameters alone), an effect of the library
/// with them, or a sensor time offset with them.
typedef struct dct_diag_candidate {
    char name[48]; ///< effect name, "none" or "sensor_delay"
    unsigned param_count;
    double params[DCT_EFFECT_MAX_PARAMS];      ///< fitted on every shift (sensor_delay: the delay, s)
    char channel[40];                          ///< sensor_delay: the lagging channel, else ""
    double nuisance[DCT_DIAG_NUISANCE];        ///< fitted factors, with this hypothesis, on every shift
    double train_gap;                          ///< normalised gap of that fit
    double fold_gap[DCT_DIAG_MAX_FOLDS];       ///< held-out gap of each fold
    double fold_train_gap[DCT_DIAG_MAX_FOLDS]; ///< each fold's gap on its own training shifts
    double heldout_gap;                        ///< pooled over the folds
    double effect_share;                       ///< 1 - heldout_gap / none's: what the effect adds to the nuisance
    double evidence;                           ///< held-out test statistic against none (docs/diagnose.md)
    double block_share;                        ///< the largest share of none's held-out gap it removes in one block
    char block[64];                            ///< that block ("engine_speed_rpm firing envelope", ...)
    bool named;                                ///< passes the test and the share: it may be the verdict
    double score;                              ///< heldout_gap / none's held-out gap (ranking, lower is better)
    int class_id;                              ///< candidates with the same id cannot be told apart
    double signature_cosine;                   ///< with the best candidate's signature
    bool refitted; ///< its nuisance was fitted again with the effect on (docs/diagnose.md "Re-fitted joint fit")
} dct_diag_candidate;

typedef struct dct_diag_report {
    size_t shift_count, train_count, heldout_count; ///< per fold: train_count fitted, heldout_count predicted
    size_t folds;                                   ///< cross-validation folds (1 with a single shift)
    bool holdout;                                   ///< false with a single shift: scored on the training shift
    char where_phase[16];
    char where_channel[40];
    char effect[48];      ///< the chosen candidate, "none" or "unknown"
    char same_class[256]; ///< candidates that cannot be told apart from it ("a, b")
    double confidence;    ///< 0..1
    double params[DCT_EFFECT_MAX_PARAMS];
    unsigned param_count;
    char channel[40];                   ///< sensor_delay's channel
    double nuisance[DCT_DIAG_NUISANCE]; ///< the verdict's nuisance factors (none's for none and unknown)
    double gap_before;                  ///< nominal model, before any fit (every shift)
    double gap_nuisance;                ///< held-out gap of the nuisance-only model
    double gap_after;                   ///< held-out gap of the verdict's hypothesis
    double shrink_fraction;             ///< 1 - gap_after / gap_before: how far the gap shrinks
    double effect_share;                ///< 1 - gap_after / gap_nuisance: the effect's own share
    double noise_gap;                   ///< the gap the recorder noise alone gives
    double generalisation_excess;       ///< nuisance only: mean over folds of held-out gap - training gap
    double scatter_gap;                 ///< ... its standard error over the folds (the held-out scatter)
    unsigned nuisance_at_bound;         ///< nuisance parameters the nuisance-only fit holds at a bound
    double strain_evidence;             ///< 2 log LR of widening those bounds: the data want another plant
    bool none_moved;                    ///< none took the nuisance basin an effect's re-fit found
    double fold_gap_none[DCT_DIAG_MAX_FOLDS], fold_gap_after[DCT_DIAG_MAX_FOLDS];
    double twist_gap_before, twist_gap_after;                   ///< damper twist-rate gaps (report)
    double shift_time_error_before_s, shift_time_error_after_s; ///< mean |error| over the synchronised shifts
    size_t unsynchronised_shifts; ///< measured shifts that do not synchronise before their records end
    dct_diag_stats before, after; ///< of the last shift (held out in its fold)
    dct_diag_candidate candidates[DCT_DIAG_MAX_CANDIDATES];
    size_t candidate_count;   ///< named ones first, then by evidence
    unsigned simulations;     ///< replays the diagnosis ran
    char stage[DCT_NAME_MAX]; ///< the life stage the shifts were replayed at ("mixed": the sidecars differ)
    bool at_life;             ///< replayed at the friction law of life_km instead (dctcal diagnose --life-km)
    double life_km;           ///< km, with at_life (NAN otherwise)
    /// Where it came from: "sidecars"; the caller sets "identified" (dctcal identify's stage,
    /// docs/identify.md) or "sidecars and identified" when some sidecars gave none.
    char stage_source[32];
} dct_diag_report;

/// The part of a recording the diagnosis replays (docs/diagnose.md): from
/// DCT_DIAG_WINDOW_BEFORE_S before the shift command to the problem's max_shift_time_s
/// plus DCT_DIAG_WINDOW_AFTER_S after it: the shift must synchronise within
/// max_shift_time_s, so nothing later can change the diagnosis, and its cost no longer
/// grows with the recording's length.
#define DCT_DIAG_WINDOW_BEFORE_S 0.5
#define DCT_DIAG_WINDOW_AFTER_S  0.5
/// Samples a record needs before its shift command: the noise is estimated there from their
/// second differences (10 samples give 8; a 50 Hz record of dctcal synth has 15).
#define DCT_DIAG_NOISE_SAMPLES 10
/// [*from_s, *to_s]: the window of shift m under the model's problem.
void dct_diag_window(const dct_model *model, const dct_measured *m, double *from_s, double *to_s);

/// Checks a measured shift against the problem before anything is replayed: its sidecar's
/// stage is a life stage of every clutch's friction, and its rise rate and maximum pressure
/// lie in the problem's calibration ranges. DCT_ERR_VALUE with "SIDECAR: key 'k': value
/// ...: expected ..." in err otherwise.
dct_status dct_diag_check_shift(const dct_model *model, const dct_measured *m, char *err, size_t err_size);

/// Diagnoses measured shifts (at least 1) against the model (docs/diagnose.md): fits the
/// nuisance parameters, every hypothesis with them, and scores each by cross-validation over
/// the shifts (one fold per shift, up to DCT_DIAG_MAX_FOLDS; a single shift is scored on
/// itself). DCT_ERR_VALUE if a shift does not pass dct_diag_check_shift or cannot be replayed
/// (message in err). Each shift is replayed as given: cut it to dct_diag_window first (dctcal
/// diagnose does). Set def->problem to the model's problem for the plant nuisance parameters.
dct_status dct_diagnose(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                        const dct_diag_def *def, dct_diag_report *out, char *err, size_t err_size);

/// Residual statistics of one shift with the given effects (NULL = nominal).
dct_status dct_diag_shift_stats(const dct_model *model, const dct_measured *m, const dct_effects *fx,
                                const dct_diag_def *def, dct_diag_stats *out, char *err, size_t err_size);

/// The files dct_diag_write makes in its folder (NULL-terminated): what a caller checks against
/// its inputs before minutes of fitting (tests check it against what is written).
extern const char *const dct_diag_result_names[];

/// Writes diagnosis.json and report.md (with the overlay picture of the first held-out shift) to dir.
dct_status dct_diag_write(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                          const dct_diag_def *def, const dct_diag_report *report, const char *dir, char *err,
                          size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
