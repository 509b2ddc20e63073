// SPDX-License-Identifier: MIT
/// The diagnosis's hypotheses (docs/diagnose.md "Which"): the nuisance-only model and every
/// candidate effect with the nuisance parameters, each fitted on training shifts and scored
/// on held-out ones by cross-validation over the shifts.
#ifndef DCTCAL_DIAG_HYPOTHESES_H
#define DCTCAL_DIAG_HYPOTHESES_H

#include <stddef.h>

#include "dctcal/diagnose.h"
#include "diagnose/nuisance.h"

#define DIAG_BLOCKS 16 ///< residual blocks: 6 low-passed channels, then 5 channels x {firing, high} envelopes

/// One hypothesis's fit and its cross-validated score.
typedef struct diag_hypothesis {
    char name[48];                                         ///< "none", an effect of the library, or "sensor_delay"
    const dct_effect_info *effect;                         ///< NULL for none and sensor_delay
    unsigned param_count;                                  ///< the effect's (sensor_delay: 1, the delay)
    double params[DCT_EFFECT_MAX_PARAMS];                  ///< physical values, fitted on every shift
    int delay_channel;                                     ///< sensor_delay: the lagging channel (diag channel index)
    double u[DIAG_NUISANCE_COUNT];                         ///< nuisance, normalised, fitted on every shift with it
    double train_gap;                                      ///< normalised gap of that fit (every shift)
    double fold_gap[DCT_DIAG_MAX_FOLDS];                   ///< held-out normalised gap of each fold
    double fold_train_gap[DCT_DIAG_MAX_FOLDS];             ///< the gap of each fold's fit on its training shifts
    double heldout_gap;                                    ///< pooled over the folds
    double fold_block_ss[DCT_DIAG_MAX_FOLDS][DIAG_BLOCKS]; ///< held-out sum of squares per fold and block
    double fold_block_n[DCT_DIAG_MAX_FOLDS][DIAG_BLOCKS];  ///< ... and the values it sums
    bool refitted; ///< its joint fit was re-linearised at its own nuisance point (docs/diagnose.md)
} diag_hypothesis;

/// The outcome: hypotheses[0] is none; nominal_gap is the gap before any fit (every shift).
typedef struct diag_hypotheses {
    diag_hypothesis list[DCT_DIAG_MAX_CANDIDATES];
    size_t count;
    size_t folds;                         ///< cross-validation folds (1: a single shift, scored on itself)
    double nominal_gap;                   ///< nominal model, no fit, every shift
    double noise_gap;                     ///< the gap the recorder noise alone gives (from each channel's noise)
    double fold_neff[DCT_DIAG_MAX_FOLDS]; ///< effective independent values of each fold's held-out residual
    double fold_block_neff[DCT_DIAG_MAX_FOLDS][DIAG_BLOCKS]; ///< ... per block
    unsigned at_bound;      ///< nuisance parameters the nuisance-only fit holds at a bound
    double strain_evidence; ///< 2 log likelihood ratio of widening those bounds (docs/diagnose.md)
    bool none_moved;        ///< none took a basin an effect's re-fit found (docs/diagnose.md)
    unsigned simulations;
} diag_hypotheses;

/// Progress: called once per step (the total is diag_hypotheses_steps()).
typedef void (*diag_step_fn)(void *user, const char *what);
unsigned diag_hypotheses_steps(const dct_diag_def *def, dct_measured *const *shifts);

/// Fits and scores every hypothesis. The problem is the model's own (borrowed, changed and
/// restored under a lock while nuisance models are compiled).
dct_status diag_hypotheses_run(const dct_model *model, dct_problem *problem, dct_measured *const *shifts,
                               size_t shift_count, const dct_diag_def *def, diag_step_fn step, void *step_user,
                               diag_hypotheses *out, char *err, size_t err_size);

/// Shift m simulated under hypothesis h (its nuisance, effects and sensor delay), on the
/// measured time stamps, for the report's statistics and pictures.
dct_status diag_hypothesis_channels(const dct_model *model, dct_problem *problem, const dct_measured *m,
                                    const diag_hypothesis *h, const dct_diag_def *def, channels *out, char *err,
                                    size_t err_size);

/// Name of residual block b ("engine_speed_rpm low", "drum_speed_rpm firing", ...).
const char *diag_block_name(int b, char *buf, size_t size);

/// The effects of hypothesis h (zero for none and sensor_delay).
void diag_hypothesis_effects(const diag_hypothesis *h, dct_effects *fx);

/// Most life stages a state fit looks at.
#define DIAG_MAX_STAGES 16

/// The nuisance-only fit with the friction state free (dctcal identify, docs/identify.md).
typedef struct diag_state_fit {
    size_t stage_index;                                   ///< the stage look's best: where the fit started
    double stage_gap[DIAG_MAX_STAGES];                    ///< each stage's coarse-look gap (INFINITY: no replay)
    double u[DIAG_NUISANCE_COUNT];                        ///< the fitted point, normalised
    bool free[DIAG_NUISANCE_COUNT];                       ///< inside its bounds (the others are held)
    double cov[DIAG_NUISANCE_COUNT][DIAG_NUISANCE_COUNT]; ///< covariance of u (0 for held ones)
    double cov_cluster[DIAG_NUISANCE_COUNT][DIAG_NUISANCE_COUNT]; ///< cluster-robust covariance of u
    size_t clusters;                                              ///< its clusters (docs/identify.md)
    bool cov_ok;                                                  ///< false: too few independent values
    double sumsq, n_values, n_effective;                          ///< the fitted residual
    double gap;                                                   ///< its normalised gap (every shift)
    double fold_u[DCT_DIAG_MAX_FOLDS][DIAG_NUISANCE_COUNT];       ///< the point without each fold (linear step)
    size_t fold_count;                                            ///< 0 with one shift
    double level_low, level_high; ///< the friction level's profile interval (normalised, 95 %)
    bool profile_ok;
    size_t start_count;                     ///< Gauss-Newton starts (the best looks)
    size_t start_stage[2];                  ///< each start's stage
    double start_gap[2];                    ///< each start's final gap
    double start_u[2][DIAG_NUISANCE_COUNT]; ///< each start's fitted point
    unsigned simulations;
} diag_state_fit;

/// Replays every shift at each of the `stages` (ignoring the sidecars' stage) with the coarse
/// friction look, fits the nuisance parameters by Gauss-Newton from the two best stages and
/// keeps the better fit; gives its covariance and its leave-one-fold-out linear steps.
dct_status diag_fit_state(const dct_model *model, dct_problem *problem, dct_measured *const *shifts, size_t shift_count,
                          const dct_diag_def *def, const char *const *stages, size_t stage_count, diag_state_fit *out,
                          char *err, size_t err_size);

#endif
