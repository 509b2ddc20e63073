// SPDX-License-Identifier: MIT
/// The maps of a grid sweep (dctcal sweep: sweep_metrics.png, sweep_cost.png): every grid
/// point drawn as a flat cell of its measured value (no interpolation, no contours), the
/// grid points, the optimum and the infeasible points marked.
#ifndef DCTCAL_SWEEP_PLOT_H
#define DCTCAL_SWEEP_PLOT_H

#include <stddef.h>

#include "dctcal/plot.h"
#include "dctcal/search.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The name of the data file the scripts read (in the folder of the pictures).
#define DCT_SWEEP_GRID_DAT "sweep_grid.dat"

/// Writes the grid of `r` (n x m trials in grid order: x0 outer, as the "grid" and
/// "grid:levels" methods return them) to `path` atomically, one row per point: x0 x1
/// shift_time_s hub_std_rpm friction_loss_J stick_slip cost feasible, then the cell
/// x0_lo x0_hi x1_lo x1_hi (half-way to the neighbouring grid values; at the edges the
/// half-step mirrored), a blank line after each x0. A metric that a failed run did not
/// produce, and the cost of a failed run, are "nan". DCT_ERR_IO on failure,
/// DCT_ERR_VALUE when r holds fewer than n x m trials.
dct_status dct_sweep_write_grid(const char *path, const dct_search_result *r, unsigned n, unsigned m);

/// The four metric maps (2 x 2: shift time, hub speed std, friction loss, stick-slip
/// count with a discrete palette of integer steps) as one script reading
/// DCT_SWEEP_GRID_DAT; `title` names the run. NULL when out of memory; destroy with
/// dct_plot_destroy.
dct_plot *dct_sweep_metrics_script(const dct_search_result *r, unsigned n, unsigned m, const char *title);

/// The cost map, same marks. NULL when out of memory.
dct_plot *dct_sweep_cost_script(const dct_search_result *r, unsigned n, unsigned m, const char *title);

/// Writes dir/sweep_grid.dat and draws dir/sweep_metrics.png and dir/sweep_cost.png (dir
/// is a staging folder: dctcal/outputs.h). DCT_ERR_IO with a message in err on failure.
dct_status dct_sweep_plots(const char *dir, const dct_search_result *r, unsigned n, unsigned m, const char *title,
                           char *err, size_t err_size);

#ifdef __cplusplus
}
#endif

#endif
