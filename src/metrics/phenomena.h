// SPDX-License-Identifier: MIT
/// The metrics that separate the phenomena (docs/metrics.md, "Metrics that separate the
/// phenomena"): self-excitation, shuffle, handover share, tie-up, mesh dynamic factor,
/// minimum hub speed, slip reversal. Private to the metrics part.
#ifndef DCTCAL_METRICS_PHENOMENA_H
#define DCTCAL_METRICS_PHENOMENA_H

#include <stddef.h>

#include "dctcal/metrics.h"

/// Indices of the trace's grid rows (the rule of docs/metrics.md: time within 1e-3 dt of
/// t0 + k dt, first row of each k), in order. `idx` holds trace->row_count entries.
size_t dct_metrics_grid_rows(const dct_trace *trace, int time_col, double dt_s, size_t *idx);

/// Fills the phenomenon metrics of a synchronised run into `out` (NAN where a column or
/// instant it needs is missing). `window_end_s` ends the std window (t_sync + post-shift time).
dct_status dct_metrics_phenomena(const dct_model *model, const dct_sim_result *r, const size_t *grid, size_t n,
                                 double window_end_s, dct_metrics *out);

#endif
