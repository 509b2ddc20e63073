// SPDX-License-Identifier: MIT
/// Honest synchronisation of the on-coming clutch (docs/metrics.md, "Synchronisation"): the
/// drive-sense slip s = -w_rel must stay inside the band 0 <= s <= band without a break for
/// the dwell; t_sync is the start of the first such stay. The simulator feeds the tracker an
/// observation at every event and grid step (inside or not, found by its band roots) and a
/// time event at the end of a pending stay; the tracker keeps the counters that say why a run
/// did not get there. Plain data: no integrator, no plant.
#ifndef DCTCAL_SIM_SYNC_H
#define DCTCAL_SIM_SYNC_H

#include <stdbool.h>
#include <stddef.h>

typedef struct dct_sync_tracker {
    double band_radps;         ///< upper edge of the band (drive sense), rad/s
    double dwell_s;            ///< required stay
    bool armed;                ///< observing: from the shift command until confirmed or given up
    bool confirmed;            ///< synchronised
    bool inside;               ///< in the band at the last observation
    bool reversed;             ///< slipping in reverse (hub faster than drum) at the last observation
    double t_enter_s;          ///< start of the current stay, NAN outside
    double t_sync_s;           ///< start of the confirmed stay, NAN until confirmed
    unsigned entries;          ///< band entries since the command
    unsigned exits;            ///< band exits (a reversal included)
    unsigned reversals;        ///< entries into reverse slip since the command
    double t_first_reversal_s; ///< NAN if none
    double longest_stay_s;     ///< longest finished (or, at give-up, pending) stay
    double min_slip_radps;     ///< smallest drive-sense slip seen before the first entry
    double t_min_slip_s;
} dct_sync_tracker;

/// A tracker with the band (rad/s, > 0) and dwell (s, >= 0), not yet armed.
void dct_sync_init(dct_sync_tracker *z, double band_radps, double dwell_s);

/// Starts observing at t (the shift command).
void dct_sync_arm(dct_sync_tracker *z, double t);

/// One observation at t: whether the slip is inside the band, the drive-sense slip (rad/s)
/// and whether the clutch slips in reverse. Does nothing unless armed and unconfirmed.
void dct_sync_observe(dct_sync_tracker *z, double t, bool inside, double slip_drive_radps, bool reversed);

/// Time at which the pending stay completes its dwell, or INFINITY.
double dct_sync_next_event(const dct_sync_tracker *z);

/// At a time event: confirms the pending stay when its dwell is complete at t (to a relative
/// 1e-12). Returns whether it confirmed now.
bool dct_sync_confirm(dct_sync_tracker *z, double t);

/// The run ends at t without confirmation: a pending stay counts for the longest stay.
void dct_sync_give_up(dct_sync_tracker *z, double t);

/// Why the run did not synchronise, from the counters (empty when confirmed). `stick_slips`
/// is the on-coming's lock-to-slip count, `give_up_s` the time allowed after the command.
void dct_sync_reason(const dct_sync_tracker *z, size_t stick_slips, double give_up_s, char *buf, size_t size);

#endif
