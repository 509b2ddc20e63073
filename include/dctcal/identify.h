// SPDX-License-Identifier: MIT
/// The clutch's friction state from measured shifts (docs/identify.md): the on-coming clutch's
/// static coefficient and its gradient at lock-up, with confidence intervals, placed on the
/// problem's life axis without being told the stage.
#ifndef DCTCAL_IDENTIFY_H
#define DCTCAL_IDENTIFY_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/diagnose.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_IDENTIFY_MAX_STAGES 16 ///< life stages the stage look compares (a problem with more is refused)

/// One stage of the stage look: the gap its coarse fit leaves.
typedef struct dct_identify_look {
    char stage[DCT_NAME_MAX];
    double gap; ///< normalised gap after the coarse friction look at this stage (INFINITY: no replay)
} dct_identify_look;

typedef struct dct_identify_report {
    size_t shift_count;
    char clutch[DCT_NAME_MAX];   ///< the on-coming clutch
    char friction[DCT_NAME_MAX]; ///< its friction model
    dct_identify_look looks[DCT_IDENTIFY_MAX_STAGES];
    size_t look_count;
    char reference_stage[DCT_NAME_MAX]; ///< the best look: the stage the fitted factors scale
    /// The fitted state and its 95 % intervals (the fit's covariance, docs/identify.md).
    double mu_s, mu_s_low, mu_s_high;                                     ///< static coefficient
    double gradient_per_mps, gradient_low_per_mps, gradient_high_per_mps; ///< dmu/dv at lock-up, 1/(m/s)
    double mu_at_1mps;                                                    ///< mu at 1 m/s sliding speed (the shape)
    /// Standard deviations of (mu_s, gradient): from the fit's curvature and from the jackknife
    /// over the cross-validation folds; the intervals use the wider.
    double sd_curvature[2], sd_scatter[2];
    bool have_scatter; ///< false with one shift: no fold to leave out
    /// mu_s's profile interval: every other factor re-fitted inside its bounds (docs/identify.md).
    double mu_s_profile_low, mu_s_profile_high;
    /// The other Gauss-Newton start (the second-best look), where it ended: a second optimum.
    /// Within the interval when 2 log LR = n_effective ln(SS_alt / SS_best) < chi2(1, 0.95).
    char alt_stage[DCT_NAME_MAX]; ///< "" with one stage
    double alt_mu_s, alt_gradient_per_mps, alt_gap, alt_evidence;
    bool alt_within;
    /// On the life axis (the friction's life law, placed by the static coefficient).
    double life_km, life_low_km, life_high_km;
    char stage[DCT_NAME_MAX];           ///< the stage whose life range holds life_km
    int beyond;                         ///< 0 inside the law's range; +1 mu_s above its newest, -1 below its oldest
    double law_gradient_per_mps;        ///< the law's gradient at life_km
    bool gradient_agrees;               ///< the law's gradient lies inside the fitted gradient's interval
    char given_stage[DCT_NAME_MAX];     ///< the sidecars' stage when every one gives the same ("" otherwise)
    int given_agrees;                   ///< -1 no stage given, 1 its life range meets the interval, 0 not
    double nuisance[DCT_DIAG_NUISANCE]; ///< the fitted factors
    bool at_bound[DCT_DIAG_NUISANCE];   ///< held at its bound (no interval from it)
    double level_correlation[DCT_DIAG_NUISANCE]; ///< correlation of the friction level with each factor
    bool intervals;                              ///< false: too few independent values for a covariance
    /// What the friction factors' documented ranges alone allow at the reference stage
    /// (docs/identify.md section 2); an interval at least this wide is not constrained by the data.
    double mu_s_span_low, mu_s_span_high, gradient_span_low, gradient_span_high;
    bool mu_s_constrained, gradient_constrained; ///< the 95 % interval is narrower than that span
    double gap_look;                             ///< after the stage look (the reference stage, coarse friction look)
    double gap;                                  ///< after the fit
    double n_effective;                          ///< independent values in the residual
    unsigned simulations;
} dct_identify_report;

/// Identifies the friction state from measured shifts (at least 1, each cut to
/// dct_diag_window; the sidecars' stage is not used by the estimate). Uses def's fidelity,
/// threads, fit_evaluations, problem (required: the friction factors compile models) and
/// progress. DCT_ERR_VALUE (message in err): a shift outside the problem's ranges, more than
/// DCT_IDENTIFY_MAX_STAGES stages, or no replay at any stage.
dct_status dct_identify(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                        const dct_diag_def *def, dct_identify_report *out, char *err, size_t err_size);

/// The files dct_identify_write makes in its folder (NULL-terminated): what a caller checks
/// against its inputs before minutes of fitting (tests check it against what is written).
extern const char *const dct_identify_result_names[];

/// Writes identify.json, identify.md and friction.png (measured and fitted friction against
/// slip speed) to dir.
dct_status dct_identify_write(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                              const dct_diag_def *def, const dct_identify_report *report, const char *dir, char *err,
                              size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
