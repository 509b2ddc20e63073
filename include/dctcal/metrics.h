// SPDX-License-Identifier: MIT
/// Shift-quality metrics (paper section 4, eq. 51-52), defined in docs/metrics.md.
#ifndef DCTCAL_METRICS_H
#define DCTCAL_METRICS_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/model.h"
#include "dctcal/run_record.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_METRICS_SENSITIVITY_POINTS 6
/// Most meshes whose dynamic factor the metrics keep (= DCT_PROBLEM_MAX_MESHES).
#define DCT_METRICS_MAX_MESHES 64

typedef struct dct_metrics {
    bool synchronised;
    double shift_time_s;       ///< t_sync - t_command; NAN if not synchronised
    double hub_speed_std_rpm;  ///< on-coming hub speed about its least-squares line, window [t_command, t_end]
    unsigned stick_slip_count; ///< on-coming break-aways after first lock whose episode peak >= hysteresis
    double stick_slip_soft;    ///< smooth count: sum over episodes of p^2/(p^2 + h^2), p = peak slip, h = hysteresis
    unsigned raw_lock_to_slip; ///< the same without the hysteresis
    double friction_loss_j;    ///< both clutches, integral of tau*|w_rel| over [t_command, t_end]
    double end_slip_rpm;       ///< mean |slip| of the on-coming over the post-shift window
    double micro_slip_threshold_nm; ///< on-coming capacity at max pressure (T_hold)
    double window_start_s, window_end_s;
    double hysteresis_radps; ///< the rule used for stick_slip_count
    double sensitivity_hysteresis_radps[DCT_METRICS_SENSITIVITY_POINTS];
    unsigned sensitivity_count[DCT_METRICS_SENSITIVITY_POINTS]; ///< count at each hysteresis
    /* metrics that separate the phenomena (docs/metrics.md); NAN when not synchronised */
    double self_excitation_rpm; ///< sqrt2 x RMS of the on-coming hub speed high-passed, before t_sync
    double shuffle_rpm;         ///< half peak-to-peak of the hub speed band-passed, after t_sync
    double handover_share_min;  ///< least clutch share of the engine torque in the handover / its pre-shift value
    double tie_up_nm;           ///< largest off-going torque against its pre-shift sense before it opens
    double tie_up_j;            ///< friction work done while tied up
    double mesh_dynamic_factor[DCT_METRICS_MAX_MESHES]; ///< per mesh: peak |F| / peak |50 ms average of F|
    char mesh_names[DCT_METRICS_MAX_MESHES][DCT_NAME_MAX];
    int mesh_count;
    double mesh_dynamic_factor_max;
    /// per mesh: max |F|/|50 ms average of F| at the samples where the mesh is loaded
    /// (|average| >= 0.25 x its peak in the window)
    double mesh_local_factor[DCT_METRICS_MAX_MESHES];
    double mesh_local_factor_max;
    int mesh_separations[DCT_METRICS_MAX_MESHES]; ///< loaded mesh leaves its drive flank; -1 unknown
    double min_hub_speed_rpm;                     ///< lowest speed of either hub, window [t_command, window_end]
    double hub_speed_dip_rpm;         ///< largest drop of either hub below its 50 ms centred average, same window
    double vehicle_accel_before_mps2; ///< mean vehicle acceleration over 50 ms before the command
    double vehicle_accel_peak_mps2;   ///< peak vehicle acceleration, [t_command, window_end], 10 ms difference
    int slip_reversal; ///< 1: the on-coming slipped in reverse after the off-going opened; 0 no; -1 unknown
} dct_metrics;

/// Computes the metrics of a finished run (needs result->trace) exactly as defined in
/// docs/metrics.md. A run that did not synchronise (result->synchronised false, the honest
/// rule of docs/metrics.md "Synchronisation") gets no metric: every value is NAN (counts 0,
/// slip_reversal -1) and metrics.json writes null. model, result and out are borrowed. Only rows on the uniform output
/// grid (model->solver.output_interval_s, origin at the first row; the first row of
/// each grid instant) enter the trace-based metrics; event rows are skipped; the
/// hysteresis is model->metrics.stick_slip_hysteresis_radps.
/// `out` is always filled (NAN / 0 where undefined). Returns DCT_ERR_VALUE if the model
/// has no shift, the hysteresis or output interval is invalid, the model
/// has more clutches than result->friction_loss_j holds, there is no trace, or the
/// trace lacks "time_s", the on-coming hub "<body>_speed_rpm" or the on-coming
/// "<clutch>_slip_rpm" column.
dct_status dct_metrics_compute(const dct_model *model, const dct_sim_result *result, dct_metrics *out);

/// Standard deviation of y about its least-squares straight line in t, the reading of
/// eq. (51) documented in docs/metrics.md: sqrt(sum r_i^2 / n), r the residuals of the
/// line (population divisor n). Centres t and y before forming sums. Returns NAN when
/// n < 3 (a line through two points leaves no residual to measure) or when all t are
/// equal (no line is defined); NaN inputs propagate.
double dct_metrics_detrended_std(const double *t, const double *y, size_t n);

/// Writes the metrics of one run as a JSON object to `path` atomically (temporary file
/// in the same directory, fsync, rename over `path`; on failure the temporary is
/// removed and an existing `path` is left untouched). Keys are listed in
/// docs/metrics.md ("metrics.json"); non-finite numbers are written as null, strings
/// are JSON-escaped, a NULL string is written as null. `result` may be NULL: its fields
/// (effective inputs, solver statistics, energy ledger, status) are then null.
/// Returns DCT_OK or DCT_ERR_IO.
dct_status dct_metrics_write_json(const dct_metrics *m, const dct_sim_result *r, const char *problem_name,
                                  const char *stage, const char *fidelity, const char *path);

#ifdef __cplusplus
}
#endif

#endif
