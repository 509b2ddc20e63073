// SPDX-License-Identifier: MIT
/// Pictures drawn with gnuplot (Debian package gnuplot-nox), run as a child process.
#ifndef DCTCAL_PLOT_H
#define DCTCAL_PLOT_H

#include "dctcal/model.h"
#include "dctcal/status.h"

/// Draws a shift like the paper's Fig. 13 from a trace CSV written by dct_trace_write_csv:
/// the clutch drum/hub speeds (rpm) above, the clutch torques (N m) below. The PNG goes
/// to a temporary file renamed to `png_path` when gnuplot succeeds. DCT_ERR_IO when
/// gnuplot is missing or fails (message in err).
dct_status dct_plot_shift(const dct_model *model, const char *csv_path, const char *png_path, const char *title,
                          char *err, size_t err_size);

/// Runs a gnuplot script (text) whose output file is `out_path`: the script must use the
/// placeholder "@OUT@" for the output file name; it is replaced by a temporary name that
/// is renamed to out_path on success.
dct_status dct_plot_run_script(const char *script, const char *out_path, char *err, size_t err_size);

#endif
