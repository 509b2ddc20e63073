// SPDX-License-Identifier: MIT
/// Shift-quality metrics (paper section 4, eq. 51-52), defined in docs/metrics.md.
#ifndef DCTCAL_METRICS_H
#define DCTCAL_METRICS_H

#include <stdbool.h>

#include "dctcal/model.h"
#include "dctcal/sim.h"
#include "dctcal/status.h"

#define DCT_METRICS_SENSITIVITY_POINTS 6

typedef struct dct_metrics {
    bool synchronised;
    double shift_time_s;          ///< t_sync - t_command; NAN if not synchronised
    double hub_speed_std_rpm;     ///< on-coming hub speed about its least-squares line, window [t_command, t_end]
    unsigned stick_slip_count;    ///< on-coming break-aways after first lock whose episode peak >= hysteresis
    unsigned raw_lock_to_slip;    ///< the same without the hysteresis
    double friction_loss_j;       ///< both clutches, integral of tau*|w_rel| over [t_command, t_end]
    double end_slip_rpm;          ///< mean |slip| of the on-coming over the post-shift window
    double micro_slip_threshold_nm; ///< on-coming capacity at max pressure (T_hold)
    double window_start_s, window_end_s;
    double hysteresis_radps;      ///< the rule used for stick_slip_count
    double sensitivity_hysteresis_radps[DCT_METRICS_SENSITIVITY_POINTS];
    unsigned sensitivity_count[DCT_METRICS_SENSITIVITY_POINTS]; ///< count at each hysteresis
} dct_metrics;

/// Computes the metrics of a finished run (needs result->trace). DCT_ERR_VALUE if the
/// model has no shift or the trace lacks the on-coming hub column.
dct_status dct_metrics_compute(const dct_model *model, const dct_sim_result *result, dct_metrics *out);

/// Standard deviation of y about its least-squares straight line in t (n >= 3), the
/// reading of eq. (51) documented in docs/metrics.md.
double dct_metrics_detrended_std(const double *t, const double *y, size_t n);

#endif
