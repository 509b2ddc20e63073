// SPDX-License-Identifier: MIT
/// A vehicle's own shift controller from its logged commands and engine torque
/// (docs/controller-id.md): the off-going release (holding pressure, step or none, release
/// delay and rate), the on-coming fill (pulse pressure and time, the time the ramp starts) and
/// the engine's open-loop torque reduction (fraction, delay, restore time), and whether the
/// recording is such an open-loop controller at all. The values map onto the problem keys of
/// the `paper` controller (docs/problem-format.md), listed by dct_controller_id_keys.
#ifndef DCTCAL_CONTROLLER_ID_H
#define DCTCAL_CONTROLLER_ID_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_CONTROLLER_ID_MAX_SHIFTS 32 ///< shifts one identification reads (more: DCT_ERR_VALUE)

/// One identified quantity: the value over all shifts (their median) and its spread (max - min).
typedef struct dct_controller_quantity {
    double value;
    double spread;
} dct_controller_quantity;

/// What one shift gives (NAN where that shift does not show it).
typedef struct dct_controller_shift_id {
    double holding_pressure_bar;   ///< off-going before the command
    double step_pressure_bar;      ///< off-going level from the command to the release start
    double release_delay_s;        ///< release start - command
    double release_rate_bar_per_s; ///< slope of the off-going ramp (> 0)
    double fill_pressure_bar;      ///< on-coming pulse level
    double fill_pulse_time_s;      ///< first sample after the pulse - command
    double fill_time_s;            ///< on-coming ramp start - command (the ramp line at the kiss command)
    double kiss_command_bar;       ///< on-coming level between the pulse and the ramp (or at the ramp start)
    double ramp_rate_bar_per_s;    ///< slope of the on-coming ramp (the sidecar's rise rate, if open loop)
    double torque_fraction;        ///< share of the map torque taken off
    double torque_delay_s;         ///< reduction start - command
    double torque_restore_start_s; ///< time the restore starts (absolute, s), NAN: not in the record
    double torque_restore_time_s;  ///< restore ramp length, NAN with no restore in the record
    double edge_guard_s;           ///< the recorder's settling after a step edge (0: it logs the command as it was)
    double rms_off_bar;            ///< reconstructed (pooled values) - logged off-going command, RMS from the command
                                   ///< on, leaving out edge_guard_s after each step edge
    double rms_on_bar;             ///< the same, on-coming, at this shift's rise rate and max pressure
    double rms_torque_nm;          ///< reconstructed - logged engine torque (bus hold applied), from the command on
    double bound_off_bar;          ///< open-loop bound of rms_off_bar: one sample's ramp travel (rate / sample rate)
    double bound_on_bar;           ///< the same for the on-coming (rise rate / sample rate)
    double bound_torque_nm; ///< the logging step: RMS of the logged torque's change from one bus value to the next
} dct_controller_shift_id;

/// The identified controller. The quantities are meaningful when open_loop is true (the
/// torque reduction's when torque_identified is also true).
typedef struct dct_controller_id {
    size_t shift_count;
    bool open_loop;   ///< every shift: an off-going fixed-rate ramp and an on-coming pulse + ramp, shared values
    char reason[320]; ///< why not open loop (empty when open_loop)
    dct_controller_quantity holding_pressure_bar;
    bool off_going_step; ///< the off-going steps below the holding pressure at the command
    dct_controller_quantity step_pressure_bar;
    dct_controller_quantity release_delay_s;
    dct_controller_quantity release_rate_bar_per_s;
    dct_controller_quantity fill_pressure_bar;
    dct_controller_quantity fill_pulse_time_s;
    dct_controller_quantity fill_time_s;
    dct_controller_quantity kiss_command_bar;
    double model_kiss_bar;   ///< the problem's on-coming kiss_point_bar (the controller's ramp start)
    bool torque_identified;  ///< an engine torque column and a reduction seen in it
    char torque_reason[160]; ///< why not (empty when identified)
    dct_controller_quantity torque_fraction;
    dct_controller_quantity torque_delay_s;
    dct_controller_quantity torque_restore_time_s; ///< over the shifts whose record holds the restore
    double rms_off_bar, rms_on_bar, rms_torque_nm; ///< largest over the shifts
    dct_controller_shift_id shifts[DCT_CONTROLLER_ID_MAX_SHIFTS];
} dct_controller_id;

/// Identifies the controller of `shifts` (borrowed; 1..DCT_CONTROLLER_ID_MAX_SHIFTS of the
/// same vehicle) on `model` (the off-going and on-coming clutch of its shift name the command
/// columns "<clutch>_pressure_cmd_bar"; the engine map and torque time constant model the
/// reported torque). A recording that is not open loop is no error: DCT_OK with open_loop false
/// and the reason. DCT_ERR_VALUE with a message: no shift in the model, no command column for
/// its clutches, too many or no shifts.
dct_status dct_controller_identify(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                   dct_controller_id *out, char *err, size_t err_size);

/// One problem key of the identified controller: a number (word NULL) or a word.
typedef void (*dct_controller_key_fn)(void *ctx, const char *path, double number, const char *word);

/// Calls `key` once for every problem key that holds the identified controller
/// (docs/controller-id.md lists them): shift.control = paper, holding pressure, step, release
/// delay and rate, fill pressure, pulse and fill time; with the torque identified and
/// `has_engine`, engine.torque_reduction (enabled, fraction, delay, restore time) and, with
/// `has_intervention`, engine.intervention.enabled = false. DCT_ERR_VALUE (no call) when id is
/// not open loop. The one list of those keys: recalibrate writes a problem file from it.
dct_status dct_controller_id_keys(const dct_controller_id *id, bool has_engine, bool has_intervention,
                                  dct_controller_key_fn key, void *ctx);

#ifdef __cplusplus
}
#endif

#endif
