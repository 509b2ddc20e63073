// SPDX-License-Identifier: MIT
/// Smooth calibration curves by construction (docs/calibration.md, "Smoothing"): along the
/// life axis, one calibration per entry is chosen from the calibrations simulated at that
/// entry (its own search, plus its neighbours' optima re-simulated there), by dynamic
/// programming over the whole curve: least summed cost plus a penalty on the change
/// between neighbours, under the tables' rules (no jump above a fraction of the range, at
/// most a given number of reversals of direction per variable, no entry above a ratio of
/// its best cost). Every cost in the result is a simulated one, never an interpolation.
#ifndef DCTCAL_SMOOTH_H
#define DCTCAL_SMOOTH_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// One simulated calibration at an entry.
typedef struct dct_smooth_candidate {
    double x[2];   ///< rise rate (bar/s), maximum pressure (bar)
    double cost;   ///< its cost there
    bool feasible; ///< it met the limits there
} dct_smooth_candidate;

/// One entry of a curve: its candidates (borrowed) and each variable's range (the span of
/// its search bounds), which scales the jump rule and the penalty.
typedef struct dct_smooth_entry {
    const dct_smooth_candidate *candidates;
    size_t count; ///< >= 1
    double range[2];
    double lower[2]; ///< the row's lower bounds (upper = lower + range): stored values stay inside
} dct_smooth_entry;

/// The rules. A path that must break one (no candidate set allows it) still exists: each
/// breach costs `breach_cost`, so the result breaks as few rules as it can.
typedef struct dct_smooth_rules {
    double jump_fraction;    ///< largest change between neighbours / range (e.g. 0.25)
    unsigned max_reversals;  ///< per variable, 0 or 1
    double entry_cost_ratio; ///< largest cost / the entry's best feasible cost (e.g. 1.10)
    double weight;           ///< penalty weight on sum over variables of (change / range)^2
    double breach_cost;      ///< added per breached rule (e.g. 1e3)
    /// Added per unit of (maximum pressure - the entry's lowest candidate's) / range: among
    /// calibrations whose costs differ by less than the simulation's noise, the lower maximum
    /// pressure (less clamp load, an earlier micro-slip threshold) wins (e.g. 1e-4).
    double tie_weight;
    /// Per variable, the step the tables store (the label map's resolution; 0 = none): a
    /// direction is read from the stored values (dct_labelmap_stored), so a change that rounds
    /// away is no change and cannot count as a reversal.
    double stored_step[2];
    /// A stored change below this fraction of the range is no direction (round-off).
    double direction_tie;
} dct_smooth_rules;

/// Chooses choice[i] (an index into entries[i].candidates) for every entry. Infeasible
/// candidates are used only at entries with no feasible one. Returns DCT_OK, DCT_ERR_VALUE
/// (an entry without candidates, a range <= 0, max_reversals > 1) or DCT_ERR_NOMEM.
/// *breaches (may be NULL) receives the number of rules the chosen path breaks.
dct_status dct_smooth_path(const dct_smooth_entry *entries, size_t n, const dct_smooth_rules *rules, size_t *choice,
                           unsigned *breaches);

#ifdef __cplusplus
}
#endif

#endif
