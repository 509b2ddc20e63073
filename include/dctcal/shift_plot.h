// SPDX-License-Identifier: MIT
/// The picture of one simulated shift (shift.png of dctcal simulate).
#ifndef DCTCAL_SHIFT_PLOT_H
#define DCTCAL_SHIFT_PLOT_H

#include <stddef.h>

#include "dctcal/model.h"
#include "dctcal/plot.h"
#include "dctcal/run_record.h"
#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Draws a shift like the paper's Fig. 13 from `trace`, written by dct_trace_write_csv to
/// dir/csv_name, into dir/png_name: the clutch drum/hub speeds (rpm) on top, the clutch
/// torques (N m) in the middle, the clutch pressures (bar; command dashed, effective solid,
/// both clutches) below, and on every panel a dotted line at each phase boundary of `run`
/// (shift command, fill end, handover, inertia start, off-going at 0 bar, micro-slip
/// engagement, synchronisation, end of the sync dwell; those that happened), tagged above
/// the top panel and listed with their times beside it. `run` may be NULL (no phase marks).
/// csv_name and png_name are plain names ([A-Za-z0-9_.-]).
dct_status dct_plot_shift(const dct_model *model, const dct_trace *trace, const dct_sim_result *run, const char *dir,
                          const char *csv_name, const char *png_name, const char *title, char *err, size_t err_size);

/// The script dct_plot_shift runs (for tests: dct_plot_commands shows its text). NULL when
/// out of memory; the caller destroys it with dct_plot_destroy.
dct_plot *dct_plot_shift_script(const dct_model *model, const dct_trace *trace, const dct_sim_result *run,
                                const char *csv_name, const char *title);

#ifdef __cplusplus
}
#endif

#endif
