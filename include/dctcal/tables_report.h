// SPDX-License-Identifier: MIT
/// Pictures and the HTML report of a calibration table set (docs/report.md). Everything
/// here reads a `const dct_tables *` (dctcal/tables.h) and borrows it for the call only;
/// nothing is kept after a function returns.
///
/// Each function first runs dct_tables_check: a table set with errors gives
/// DCT_ERR_VALUE and no file. Pictures are drawn by gnuplot through dctcal/plot.h (no
/// shell; every text from input, e.g. the problem and stage names, goes through
/// dct_plot_label). Every file is written under a temporary name and renamed when
/// complete (mode 0644), so a reader sees the old file or the whole new one; on failure
/// an existing file is left untouched. `msg` (msg_size bytes, may be NULL when
/// msg_size is 0) receives "wrote PATH" or the reason of the failure.
#ifndef DCTCAL_TABLES_REPORT_H
#define DCTCAL_TABLES_REPORT_H

#include <stddef.h>

#include "dctcal/search.h"
#include "dctcal/status.h"
#include "dctcal/tables.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The maps as curves over life: two panels (rise rate in bar/s, maximum pressure in
/// bar, against life in 1000 km), one coloured line per input-torque level, the search
/// bounds of each life row dashed (for the maximum pressure the lower bound is the
/// larger of the problem's bound and the torque-capacity reserve), each entry's best
/// point (best_rise_rate / best_max_pressure) as a small open circle, and rings on the
/// entries a calibrator must look at: value on a search bound, cost above
/// DCT_TABLES_ENTRY_COST_RATIO x the best cost, infeasible. `png_path` is a path whose
/// last component is a plain name (dct_plot_plain_name), e.g. "calibration/life.png";
/// its folder must exist. Returns DCT_OK, DCT_ERR_VALUE (check failed, bad name),
/// DCT_ERR_NOMEM or DCT_ERR_IO (gnuplot missing or failed, folder not writable).
dct_status dct_tables_plot_life(const dct_tables *t, const char *png_path, char *msg, size_t msg_size);

/// The Pareto view of one stage (t->stage_rows[l * stage_count + stage_index]): one panel
/// per torque level l, hub-speed std (rpm) against friction loss (J) of every
/// evaluation of that stage's search at that level, shift time as colour (one scale for
/// all panels), infeasible evaluations as grey crosses, the non-dominated front of the
/// feasible ones in these two axes joined by a line, the lowest-cost feasible evaluation
/// ringed and the table's point (the stage row) as a big red diamond. Evaluations with a
/// non-finite loss or hub std (failed runs) cannot be drawn and are counted in the panel
/// title. `evals` and `eval_counts` have t->level_count elements: evals[l] points to
/// eval_counts[l] records (NULL allowed when the count is 0), borrowed. Statuses as
/// dct_tables_plot_life; DCT_ERR_VALUE also for stage_index >= stage_count.
dct_status dct_tables_plot_pareto(const dct_tables *t, size_t stage_index, const dct_eval *const *evals,
                                  const size_t *eval_counts, const char *png_path, char *msg, size_t msg_size);

/// One self-contained HTML5 file (inline CSS, the pictures embedded as base64 data URIs,
/// no script, no external reference): title with the problem name, provenance
/// (date, version, problem file and SHA-256, method, fidelity, seed, weights, the
/// per-level references and limits, reserve factor, smoothing), the two maps as tables
/// (torque rows x life columns, entries with a finding highlighted and explained in a
/// title attribute), the stage tables, each entry's cost against the best cost found,
/// `warnings` (one finding per line, e.g. the report of dct_tables_check; NULL or ""
/// = none) as a list, and the pictures: png_paths[i] (read now, must be a PNG file)
/// with png_captions[i] (NULL = the file name). Every text is HTML-escaped. Returns
/// DCT_OK, DCT_ERR_VALUE (check failed, a file that is not a PNG), DCT_ERR_NOMEM or
/// DCT_ERR_IO (a picture unreadable, html_path not writable: nothing is written).
dct_status dct_tables_write_report(const dct_tables *t, const char *html_path, const char *const *png_paths,
                                   const char *const *png_captions, size_t png_count, const char *warnings, char *msg,
                                   size_t msg_size);

#ifdef __cplusplus
}
#endif

#endif
