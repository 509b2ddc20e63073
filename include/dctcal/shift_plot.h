// SPDX-License-Identifier: MIT
/// The picture of one simulated shift (shift.png of dctcal simulate).
#ifndef DCTCAL_SHIFT_PLOT_H
#define DCTCAL_SHIFT_PLOT_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/model.h"
#include "dctcal/plot.h"
#include "dctcal/problem.h"
#include "dctcal/run_record.h"
#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Draws a shift like the paper's Fig. 13 from `trace` into dir/png_name: the clutch
/// drum/hub speeds (rpm) on top, the clutch torques (N m) in the middle, the clutch
/// pressures (bar; command dashed, effective solid, both clutches) below, and on every panel
/// a dotted line at each phase boundary of `run` (shift command, fill end, handover, inertia
/// start, off-going at 0 bar, micro-slip engagement, synchronisation, end of the sync dwell;
/// those that happened), tagged above the top panel and listed with their times beside it.
/// `run` may be NULL (no phase marks). png_name is a plain name ([A-Za-z0-9_.-]). gnuplot
/// reads the samples from a temporary file in dir (dct_shift_plot_data), removed afterwards.
dct_status dct_plot_shift(const dct_model *model, const dct_trace *trace, const dct_sim_result *run, const char *dir,
                          const char *png_name, const char *title, char *err, size_t err_size);

/// Every line the panels can have: the speeds of the bodies the clutches join (2 per clutch),
/// the clutch torques and the engine's, the two pressures of each clutch.
enum {
    DCT_SHIFT_PLOT_MAX_SERIES = 5 * DCT_PROBLEM_MAX_CLUTCHES + 1
};

/// The samples the picture draws: each series' (time, value) pairs, the series one after
/// the other in `xy`. A series keeps, of the trace rows in each pixel column of the panels,
/// the first, the lowest, the highest and the last (M4 aggregation): the polyline through
/// them covers the pixels of the one through every row, with a fraction of the points.
typedef struct dct_shift_plot_data {
    char name[64]; ///< the data file's plain name, as the script reads it
    double t0, t1; ///< the panels' time span
    double *xy;
    size_t pairs, capacity;
    int series_count;
    int column[DCT_SHIFT_PLOT_MAX_SERIES];                                     ///< each series' trace column (0-based)
    size_t first[DCT_SHIFT_PLOT_MAX_SERIES], count[DCT_SHIFT_PLOT_MAX_SERIES]; ///< its pairs in xy
    bool failed;                                                               ///< out of memory while thinning
} dct_shift_plot_data;

/// The script dct_plot_shift runs, reading the samples it puts in `data` from the file
/// data_name (for tests: dct_plot_commands shows its text). NULL when out of memory; the
/// caller destroys it with dct_plot_destroy and frees `data` with dct_shift_plot_data_free.
dct_plot *dct_plot_shift_script(const dct_model *model, const dct_trace *trace, const dct_sim_result *run,
                                const char *data_name, const char *title, dct_shift_plot_data *data);
void dct_shift_plot_data_free(dct_shift_plot_data *data);

#ifdef __cplusplus
}
#endif

#endif
