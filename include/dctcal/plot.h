// SPDX-License-Identifier: MIT
/// Pictures drawn with gnuplot (Debian package gnuplot-nox), run as a child process.
///
/// No text from input ever reaches gnuplot as code. A script is constant text written by
/// dctcal (dct_plot_cmd); every text derived from input (problem, body, clutch and stage
/// names, titles, column names) goes through dct_plot_label, which stores it as a line of
/// a datablock and returns the gnuplot expression that reads it back ("$L[3][2:]").
/// gnuplot does no quote parsing, backquote substitution or @macro expansion on datablock
/// lines. gnuplot is started with fork/exec (no shell) in the folder of its data files,
/// which the script names by fixed plain names, so no path appears in a script either.
#ifndef DCTCAL_PLOT_H
#define DCTCAL_PLOT_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// A script under construction.
typedef struct dct_plot dct_plot;

/// A new script for a PNG of width x height pixels; NULL when out of memory.
dct_plot *dct_plot_create(int width, int height);
void dct_plot_destroy(dct_plot *p);

/// Appends script text (printf format). Only constant text, numbers and the references
/// dct_plot_label returns may go in; never a string from input.
void dct_plot_cmd(dct_plot *p, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/// Stores `text` (control characters replaced by spaces) and returns a gnuplot string
/// expression whose value it is, valid while p lives. The one way input text enters a
/// script: use it for titles, labels and column names alike.
const char *dct_plot_label(dct_plot *p, const char *text);

/// The commands appended so far (without the label datablock and the terminal lines), valid
/// until the next dct_plot_cmd: what tests inspect. "" for an empty script.
const char *dct_plot_commands(const dct_plot *p);

/// Runs the script with gnuplot in folder `dir` (its data files are plain names there).
/// The picture goes to a temporary name in dir, renamed to dir/png_name (a plain name)
/// when gnuplot succeeds; its mode is that of every other output (0666 minus the umask,
/// dct_create_exclusive in dctcal/fsutil.h), whatever gnuplot would have made. DCT_ERR_IO when gnuplot is missing or fails (message in err,
/// with gnuplot's first complaint). The child dies with dctcal (dctcal/interrupt.h).
dct_status dct_plot_run(dct_plot *p, const char *dir, const char *png_name, char *err, size_t err_size);

/// True when name is a plain file name ([A-Za-z0-9_.-], not starting with '.'): the only
/// names a script may read or write (the data files of its folder).
bool dct_plot_plain_name(const char *name);

#ifdef __cplusplus
}
#endif

#endif
