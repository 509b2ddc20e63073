// SPDX-License-Identifier: MIT
/// From a vehicle's measured shifts to that vehicle's problem file (docs/recalibrate.md): the
/// identified friction state, the diagnosed effect and the fitted plant factors written into a
/// copy of the nominal problem, with the calibration axes moved to the vehicle's operating point.
#ifndef DCTCAL_RECALIBRATE_H
#define DCTCAL_RECALIBRATE_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/diagnose.h"
#include "dctcal/identify.h"
#include "dctcal/problem.h"
#include "dctcal/search.h"

#ifdef __cplusplus
extern "C" {
#endif

/// What the measured shifts say about the vehicle, as recalibrate writes it.
typedef struct dct_recal_vehicle {
    const dct_identify_report *identify; ///< the friction state and the life point (borrowed)
    const dct_diag_report *diagnosis;    ///< the effect and the plant factors fitted with it (borrowed)
    double life_km;                      ///< the vehicle's life: identify's, rounded to DCT_RECAL_LIFE_STEP_KM
    double input_torque_nm;              ///< the engine torque at the command (NAN: no torque column)
    double throttle;                     ///< the sidecars' throttle (NAN when they differ)
    /// The friction law at life_km equals the fitted one (every stage scaled by the ratio of the
    /// fitted parameters to the nominal law's at life_km).
    double mu_s_ratio, mu_k_ratio, k_ratio;
} dct_recal_vehicle;

#define DCT_RECAL_LIFE_STEP_KM 100.0 ///< the life is rounded to this (its interval is far wider)

/// Fills v from the identification and the diagnosis of the shifts (both already run on them):
/// the life row, the input torque (the logged engine torque over the 50 ms before each shift's
/// command, times the fitted engine-torque factor, averaged over the shifts) and the friction
/// ratios. DCT_ERR_VALUE when the fitted friction cannot be written as a valid law (a message
/// in err).
dct_status dct_recal_vehicle_make(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                  const dct_identify_report *identify, const dct_diag_report *diagnosis,
                                  dct_recal_vehicle *v, char *err, size_t err_size);

/// Writes the vehicle's problem file to out_path: the nominal problem (its file, nominal_path)
/// at the sidecars' throttle and, when `corrected`, with the fitted plant: friction stages,
/// inertias, stiffnesses, vehicle mass, road load, damping scale, engine map scaled by the
/// engine-torque factor, the diagnosed effect under `effects`. The calibration axes (the TCU's
/// breakpoints, and a label map's) stay the nominal problem's. Without `corrected` only the
/// throttle changes (the nominal plant, for the nominal entry). A relative calibration.label_map
/// is made absolute. The written file is loaded back (dct_problem_load): a file that does not
/// load is removed and its message returned (DCT_ERR_VALUE).
dct_status dct_recal_write_problem(const dct_problem *nominal, const char *nominal_path, const dct_recal_vehicle *v,
                                   bool corrected, const char *out_path, char *err, size_t err_size);

/// A table's entry at the vehicle's operating point (rise rate, maximum pressure read from the
/// table between its breakpoints as the TCU reads it: bilinear in input torque and life, held at
/// the axes' ends) and its cost on the vehicle's model and on the nominal one there.
typedef struct dct_recal_entry {
    double x[DCT_SEARCH_DIM];
    dct_eval on_vehicle, on_nominal;
} dct_recal_entry;

/// Writes DIR/recalibration.md and DIR/recalibration.json: the vehicle (life, torque, friction,
/// effect, plant factors), the nominal and the recalibrated entry with their costs, and the
/// diagnosis that drove the change. nominal_path names the nominal problem in the text.
dct_status dct_recal_write_report(const dct_recal_vehicle *v, const dct_recal_entry *nominal,
                                  const dct_recal_entry *recalibrated, const char *nominal_path, const char *dir,
                                  char *err, size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
