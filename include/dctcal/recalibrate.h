// SPDX-License-Identifier: MIT
/// From a vehicle's measured shifts to that vehicle's problem file (docs/recalibrate.md): the
/// identified friction state, the diagnosed effect and the fitted plant factors written into a
/// copy of the nominal problem with the vehicle's logged controller; the calibration axes stay the
/// nominal problem's (the TCU's breakpoints), the vehicle's entry is read between them.
#ifndef DCTCAL_RECALIBRATE_H
#define DCTCAL_RECALIBRATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "dctcal/controller_id.h"
#include "dctcal/diagnose.h"
#include "dctcal/identify.h"
#include "dctcal/problem.h"
#include "dctcal/search.h"

#ifdef __cplusplus
extern "C" {
#endif

/// What the measured shifts say about the vehicle, as recalibrate writes it.
typedef struct dct_recal_vehicle {
    /// identify's fit with the diagnosed effect switched on in the plant (borrowed,
    /// docs/recalibrate.md): the life, its interval and the stage.
    const dct_identify_report *identify;
    /// The diagnosis at that stage (borrowed): the effect with its parameters, and the friction
    /// factors and plant factors fitted jointly with it; the gaps.
    const dct_diag_report *diagnosis;
    /// The vehicle's own shift controller from its logs (borrowed, may be NULL): written into
    /// both problem files when it is open loop; otherwise the problem's controller is kept.
    const dct_controller_id *controller;
    double life_km;         ///< the vehicle's life: identify's, rounded to DCT_RECAL_LIFE_STEP_KM
    double input_torque_nm; ///< the engine torque at the command (NAN: no torque column)
    double entry_torque_nm; ///< the entries' operating torque (dct_recal_entry_torque; NAN: not made)
    double throttle;        ///< the sidecars' throttle (NAN when they differ)
    /// The on-coming clutch's law in the vehicle's file: every stage's mu_s times `level`, its fall
    /// mu_s - mu_k times `fall`, its gradient k times `gradient`, the three chosen so that the law
    /// at life_km is the fitted one. A stage the vehicle's life does not reach whose asymptote the
    /// fall would take below the lowest asymptote a problem may give (DCT_FRICTION_MU_K_LOWEST) is
    /// held there (bit s of floored_stages). An asymptote below the floor mu_min is kept: the law
    /// then meets the floor at a finite slip, as it did in the fit's replays.
    double level, fall, gradient;
    uint64_t floored_stages;
    /// NAN, or the fitted fall when the file cannot hold it: a stage the vehicle's life reaches
    /// would get an asymptote below DCT_FRICTION_MU_K_LOWEST. The fall is then reduced until that
    /// asymptote is the lowest; mu_s and the gradient at lock-up stay the fitted ones.
    double fall_reduced_from;
} dct_recal_vehicle;

#define DCT_RECAL_LIFE_STEP_KM 100.0 ///< the life is rounded to this (its interval is far wider)
#define DCT_RECAL_DIGITS       6     ///< significant digits of every value recalibrate writes

/// Fills v from the identification and the diagnosis of the shifts (both already run on them):
/// the life row, the input torque (the logged engine torque over the 50 ms before each shift's
/// command, times the fitted engine-torque factor, averaged over the shifts) and the friction
/// ratios. DCT_ERR_VALUE when the fitted friction cannot be written as a valid law (a message
/// in err).
dct_status dct_recal_vehicle_make(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                  const dct_identify_report *identify, const dct_diag_report *diagnosis,
                                  dct_recal_vehicle *v, char *err, size_t err_size);

/// The input torque the vehicle's entry is read from the tables and simulated at: v->input_torque_nm,
/// or without a torque column the torque the vehicle's engine gives at the shift command at the
/// shift's throttle (calibrate's torque for a problem without torque levels), so that the entry
/// read and the operating point it is judged at are the same. vehicle/model: the vehicle's problem
/// file loaded. DCT_ERR_VALUE with a message (a problem calibrate cannot make a level of).
dct_status dct_recal_entry_torque(const dct_problem *vehicle, const dct_model *model, const dct_recal_vehicle *v,
                                  double *torque_nm, char *err, size_t err_size);

/// The vehicle's plant effects: the nominal problem's (problem_fx, its `effects` section) with the
/// diagnosed library effect and its fitted parameters on top, by the override rule of every run
/// (dct_effects_overlay, docs/effects.md): the diagnosis fitted it on top of the problem's, and
/// the joint estimate and DIR/problem.yaml hold the same set. problem_fx itself when the verdict
/// names no plant effect (none, unknown, a sensor delay).
void dct_recal_effects(const dct_effects *problem_fx, const dct_diag_report *diagnosis, dct_effects *out);

/// Writes the vehicle's problem file to out_path: the nominal problem (its file, nominal_path)
/// at the sidecars' throttle, with the vehicle's controller when v->controller is open loop
/// (docs/controller-id.md's keys), and, when `corrected`, with the fitted plant: friction stages,
/// inertias, stiffnesses, vehicle mass, road load, damping scale, engine map scaled by the
/// engine-torque factor, `effects` rewritten as dct_recal_effects (when a plant effect is named). The calibration axes (the TCU's
/// breakpoints, and a label map's) stay the nominal problem's. Without `corrected` the plant
/// stays nominal (for the nominal entry: the same controller, the nominal car). A relative calibration.label_map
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

/// Both tables over life at the vehicle's input torque (each read between its torque breakpoints
/// as the TCU reads it), at the life breakpoints: what the picture shows.
typedef struct dct_recal_curves {
    size_t count;
    double life_km[DCT_CALIBRATION_MAX_LIFE_POINTS];
    double nominal[DCT_CALIBRATION_MAX_LIFE_POINTS][DCT_SEARCH_DIM];
    double recalibrated[DCT_CALIBRATION_MAX_LIFE_POINTS][DCT_SEARCH_DIM];
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM]; ///< the search box (drawn: an entry on it is censored)
} dct_recal_curves;

/// The files dct_recal_write_report can make in its folder (NULL-terminated).
extern const char *const dct_recal_result_names[];

/// Writes DIR/recalibration.md and DIR/recalibration.json and, with curves, DIR/recalibration.png
/// (both tables' rise rate and maximum pressure over life at the vehicle's torque, the vehicle's
/// life and its two entries marked) with its data DIR/recalibration.dat: the vehicle (life, torque, friction,
/// effect, plant factors), the nominal and the recalibrated entry with their costs, and the
/// diagnosis that drove the change. nominal_path names the nominal problem in the text. Both
/// entries NULL: no tables were made (the report says so).
dct_status dct_recal_write_report(const dct_recal_vehicle *v, const dct_recal_entry *nominal,
                                  const dct_recal_entry *recalibrated, const dct_recal_curves *curves,
                                  const char *nominal_path, const char *dir, char *err, size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
