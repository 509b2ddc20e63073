// SPDX-License-Identifier: MIT
/// Blind check of the gap diagnosis: known effects injected, the diagnosis not told.
#ifndef DCTCAL_BLINDTEST_H
#define DCTCAL_BLINDTEST_H

#include <stdbool.h>
#include <stdint.h>

#include "dctcal/diagnose.h"
#include "dctcal/variant.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_BLIND_MAX_CASES 200

typedef struct dct_blind_case {
    char truth[96];       ///< effect name, "a+b", "none", or the outside effect's name
    char truth_class[32]; ///< effect name, "none", "two effects", "outside library"
    char spec[256];       ///< injected specification with parameters
    char verdict[48];
    char same_class[256];
    char note[256]; ///< why a case could not be run
    double confidence, gap_before, gap_after, shrink;
    double twist_before, twist_after; ///< held-out damper twist-rate gaps
    bool done, correct, top2;
    bool separable;        ///< the diagnosis's none test does not explain the gap (overall or twist)
    uint64_t variant_seed; ///< foreign plant: the variant every shift of the case was made with (docs/blindtest.md)
} dct_blind_case;

typedef struct dct_blind_summary {
    size_t case_count;
    dct_shift_control control; ///< the shift control the shifts were synthesised under (never COUNT)
    dct_blind_case cases[DCT_BLIND_MAX_CASES];
    dct_plant_mode plant; ///< the plant the shifts were synthesised with (never COUNT)
} dct_blind_summary;

/// Whether case c's verdict is right: its family (dct_effect_family) is the truth's, or the
/// truth's family is in the verdict's indistinguishable class; for two effects, one of them;
/// outside the library, "unknown"; for none, "none". Reads truth, truth_class, verdict, same_class.
bool dct_blind_verdict_correct(const dct_blind_case *c);

typedef void (*dct_blind_progress_fn)(void *user, unsigned done, unsigned total, const dct_blind_case *c);

typedef struct dct_blind_def {
    unsigned cases;
    uint64_t seed;
    unsigned shifts_per_case; ///< synthesised shifts per case; the diagnosis holds out one per fold
    double perturb_fraction;  ///< plant tolerance of the synthetic car (±)
    double noise_rpm;
    dct_shift_control control; ///< of every synthesised shift (DCT_SHIFT_CONTROL_COUNT = the problem's)
    dct_diag_def diag;
    dct_blind_progress_fn progress;
    void *progress_user;
    /// DCT_PLANT_OWN (default): dctcal's plant perturbed by ±perturb_fraction; DCT_PLANT_FOREIGN: each
    /// case a foreign variant (dct_plant_variant_draw) of seed dct_blind_variant_seed(seed, case),
    /// perturb_fraction unused (docs/blindtest.md).
    dct_plant_mode plant;
} dct_blind_def;

/// The variant seed of case k of a foreign-plant blind check with seed `seed` (a stream of its
/// own: the cases' effects and operating points are those of the own-plant check).
uint64_t dct_blind_variant_seed(uint64_t seed, unsigned k);

dct_blind_def dct_blind_def_default(void);

/// Runs the blind check; synthetic shifts go to out_dir/cases/. Cases that cannot be run
/// are recorded with a note, never a crash.
dct_status dct_blindtest_run(const char *problem_path, const dct_blind_def *def, const char *out_dir,
                             dct_blind_summary *summary, char *err, size_t err_size);

typedef struct dct_blind_scores {
    unsigned failed;
    unsigned separable, top1_separable, top2_separable; ///< single in-library effects the none test does not explain
    unsigned library, top1_library;                     ///< every single in-library effect
    unsigned none_cases, false_alarms;
    unsigned outside_cases, outside_unknown;
    unsigned outside_detectable, outside_detectable_unknown; ///< those the none test does not explain
    unsigned two_cases, two_correct;
    double median_shrink;                    ///< held-out shrink of separable effect cases
    unsigned conf_count[3], conf_correct[3]; ///< confidence bins [0,0.5), [0.5,0.8), [0.8,1]
    double conf_mean[3];
} dct_blind_scores;

void dct_blind_score(const dct_blind_summary *summary, dct_blind_scores *out);

/// Writes dir/blindtest.csv (one row per case) and dir/blindtest.md (the scores against their
/// targets, the confidence calibration, the confusion matrix and the cases), each all or
/// nothing. problem_path and out_dir are the command's PROBLEM.yaml and --out, quoted in the
/// report's command line (dir may be a staging folder). DCT_ERR_IO when a file cannot be written.
dct_status dct_blind_write_report(const dct_blind_summary *summary, const dct_blind_scores *scores,
                                  const dct_blind_def *def, const char *problem_path, const char *out_dir,
                                  const char *dir);

#ifdef __cplusplus
}
#endif

#endif
