// SPDX-License-Identifier: MIT
/// The shift picture (dctcal/shift_plot.h): drawn from a trace, the model's clutches and
/// the run's key instants through the safe gnuplot driver of dctcal/plot.h.
#include "dctcal/shift_plot.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dctcal/fsutil.h"
#include "dctcal/plot.h"

enum {
    SHIFT_PLOT_WIDTH_PX = 1200,
    SHIFT_PLOT_HEIGHT_PX = 1150,
    PHASE_MAX = 8,
    TAG_ROWS = 4
};

/// Left and right edges of every panel (screen fractions): fixed, so that the three time
/// axes line up whatever the width of each panel's key; the keys and the phase legend
/// go right of panel_right.
static const double panel_left = 0.075, panel_right = 0.76;

/// The gnuplot column number (1-based) of trace column `name`, 0 if there is none. Columns
/// go by number: gnuplot does not undo the CSV quoting of a header name.
static int column_number(const dct_trace *trace, const char *name)
{
    int k = dct_trace_column(trace, name);
    return k >= 0 ? k + 1 : 0;
}

/// Appends one (time, value) pair; false when out of memory.
static bool push_pair(dct_shift_plot_data *d, double t, double y)
{
    if (d->pairs == d->capacity) {
        size_t cap = d->capacity ? 2 * d->capacity : 4096;
        double *xy = realloc(d->xy, cap * 2 * sizeof *xy);
        if (!xy) {
            return false;
        }
        d->xy = xy;
        d->capacity = cap;
    }
    d->xy[2 * d->pairs] = t;
    d->xy[2 * d->pairs + 1] = y;
    ++d->pairs;
    return true;
}

/// The pixel column of the panels that time t falls in (the panels span [t0, t1]).
static long pixel_column(double t, double t0, double t1)
{
    const long width = (long)((panel_right - panel_left) * SHIFT_PLOT_WIDTH_PX);
    double f = (t - t0) / (t1 - t0) * (double)width;
    return !(f >= 0.0) ? 0 : f >= (double)width ? width - 1 : (long)f; // a NaN time: the first column
}

/// Trace column y (0-based) against column x as a new series of d: of the rows in each pixel
/// column, the first, the lowest, the highest and the last, in row order (M4 aggregation).
/// False when out of memory.
static bool add_series_data(dct_shift_plot_data *d, const dct_trace *trace, int x, int y)
{
    const double t0 = d->t0, t1 = d->t1;
    d->column[d->series_count] = y;
    d->first[d->series_count] = d->pairs;
    size_t n = trace->row_count;
    for (size_t i = 0; i < n;) {
        long px = pixel_column(dct_trace_at(trace, i, (size_t)x), t0, t1);
        size_t lo = i, hi = i, j = i;
        for (; j < n && pixel_column(dct_trace_at(trace, j, (size_t)x), t0, t1) == px; ++j) {
            // NaN values are skipped, as gnuplot skips them: an extreme is a number.
            double v = dct_trace_at(trace, j, (size_t)y), v_lo = dct_trace_at(trace, lo, (size_t)y),
                   v_hi = dct_trace_at(trace, hi, (size_t)y);
            lo = v < v_lo || (isnan(v_lo) && !isnan(v)) ? j : lo;
            hi = v > v_hi || (isnan(v_hi) && !isnan(v)) ? j : hi;
        }
        size_t keep[4] = {i, lo < hi ? lo : hi, lo < hi ? hi : lo, j - 1};
        for (int k = 0; k < 4; ++k) {
            if ((k == 0 || keep[k] != keep[k - 1]) &&
                !push_pair(d, dct_trace_at(trace, keep[k], (size_t)x), dct_trace_at(trace, keep[k], (size_t)y))) {
                return false;
            }
        }
        i = j;
    }
    d->count[d->series_count] = d->pairs - d->first[d->series_count];
    ++d->series_count;
    return true;
}

/// One line of a plot command: trace column `y` against column `x` (1-based, 0 = not in the
/// trace), its thinned samples in the data file, titled `title`.
static void add_series(dct_plot *p, int *series, dct_shift_plot_data *d, const dct_trace *trace, int x, int y,
                       const char *color, const char *style, const char *title)
{
    if (x == 0 || y == 0 || d->failed) {
        return; // not in the trace
    }
    if (!add_series_data(d, trace, x - 1, y - 1)) {
        d->failed = true;
        return;
    }
    int k = d->series_count - 1;
    dct_plot_cmd(p,
                 "%s'%s' binary skip=%zu record=%zu format='%%float64%%float64' using 1:2 with lines %s lc rgb '%s' "
                 "title %s",
                 *series ? ", " : "", d->name, d->first[k] * 2 * sizeof(double), d->count[k], style, color,
                 dct_plot_label(p, title));
    ++*series;
}

/// A shift phase boundary: short tag on the picture, its meaning in the legend.
typedef struct phase_mark {
    double t_s;
    const char *tag;
    const char *meaning;
} phase_mark;

/// First time at or after t_from where the off-going clutch's effective pressure is 0
/// (the controller's t_off_zero; the run record does not keep it). NAN if never.
static double off_going_open_s(const dct_model *m, const dct_trace *trace, double t_from_s)
{
    if (m->off_going_clutch < 0 || !isfinite(t_from_s)) {
        return NAN;
    }
    char col[160];
    snprintf(col, sizeof col, "%s_pressure_bar", m->clutches[m->off_going_clutch].name);
    int c = dct_trace_column(trace, col), tc = dct_trace_column(trace, "time_s");
    if (c < 0 || tc < 0) {
        return NAN;
    }
    for (size_t i = 0; i < trace->row_count; ++i) {
        double t = dct_trace_at(trace, i, (size_t)tc);
        if (t >= t_from_s && dct_trace_at(trace, i, (size_t)c) <= 0.0) {
            return t;
        }
    }
    return NAN;
}

/// The run's phase boundaries inside [t0, t1], in time order. Returns their count.
static int phase_marks(const dct_model *m, const dct_trace *trace, const dct_sim_result *r, double t0, double t1,
                       phase_mark *out)
{
    if (!r) {
        return 0;
    }
    const phase_mark all[PHASE_MAX] = {
        {r->t_command_s, "cmd", "shift command"},
        {r->t_fill_end_s, "fill", "fill end, torque phase"},
        {r->t_handover_s, "hand", "handover, T_in = T_on"},
        {r->t_inertia_start_s, "inert", "inertia phase start"},
        {off_going_open_s(m, trace, r->t_fill_end_s), "open", "off-going at 0 bar"},
        {r->t_engage_s, "slip", "micro-slip engaged"},
        {r->t_sync_s, "sync", "synchronised"},
        {r->t_sync_confirmed_s, "dwell", "end of sync dwell"},
    };
    int n = 0;
    for (int k = 0; k < PHASE_MAX; ++k) {
        if (isfinite(all[k].t_s) && all[k].t_s >= t0 && all[k].t_s <= t1) {
            out[n++] = all[k];
        }
    }
    for (int i = 1; i < n; ++i) { // insertion sort: a handful of entries
        phase_mark x = out[i];
        int j = i - 1;
        for (; j >= 0 && out[j].t_s > x.t_s; --j) {
            out[j + 1] = out[j];
        }
        out[j + 1] = x;
    }
    return n;
}

/// Vertical dotted lines through every panel (arrows persist across the multiplot), the
/// tags above the top panel (labels 1..n, staggered into rows so that none overlaps its
/// neighbour) and the legend of tags with their times right of the top panel (label 99).
static void draw_phase_marks(dct_plot *p, const phase_mark *marks, int n, double t0, double t1)
{
    const double plot_px = (panel_right - panel_left) * SHIFT_PLOT_WIDTH_PX, char_px = 7.0;
    double row_end[TAG_ROWS];
    for (int r = 0; r < TAG_ROWS; ++r) {
        row_end[r] = -1.0;
    }
    for (int k = 0; k < n; ++k) {
        double t = marks[k].t_s;
        dct_plot_cmd(p,
                     "set arrow %d from first %.9g, graph 0 to first %.9g, graph 1 nohead lc rgb '#777777' dt 3 back\n",
                     k + 1, t, t);
        double f = (t - t0) / (t1 - t0);
        double half = 0.5 * ((double)strlen(marks[k].tag) * char_px + 6.0) / plot_px;
        int row = 0;
        while (row < TAG_ROWS - 1 && row_end[row] > f - half) {
            ++row;
        }
        row_end[row] = f + half;
        dct_plot_cmd(p, "set label %d '%s' at first %.9g, graph %.3f center tc rgb '#444444'\n", k + 1, marks[k].tag, t,
                     1.035 + 0.065 * row);
    }
    if (n > 0) {
        dct_plot_cmd(p, "set label 99 \"shift phases");
        for (int k = 0; k < n; ++k) {
            dct_plot_cmd(p, "\\n%-6s %.3f s  %s", marks[k].tag, marks[k].t_s, marks[k].meaning);
        }
        dct_plot_cmd(p, "\" at screen %.3f, screen 0.835 left font ',9' tc rgb '#444444'\n", panel_right + 0.015);
    }
}

/// The speeds of every body a clutch touches (drum and hubs in the DCT), without repeats.
static void plot_speeds(dct_plot *p, const dct_model *m, const dct_trace *trace, dct_shift_plot_data *d, int time_col,
                        const char *const *colors)
{
    int seen[64] = {0};
    int series = 0;
    char col[160];
    dct_plot_cmd(p, "set ylabel 'speed (rpm)'\nplot ");
    for (int c = 0; c < m->clutch_count; ++c) {
        int ends[2] = {m->clutches[c].a, m->clutches[c].b};
        for (int e = 0; e < 2; ++e) {
            int b = ends[e];
            if (b < 64 && seen[b]) {
                continue;
            }
            if (b < 64) seen[b] = 1;
            snprintf(col, sizeof col, "%s_speed_rpm", m->bodies[b].name);
            add_series(p, &series, d, trace, time_col, column_number(trace, col), colors[series % 8], "lw 1.5",
                       m->bodies[b].name);
        }
    }
    dct_plot_cmd(p, "\n");
}

/// Clutch torques (and the engine's) and the clutch pressures: the command dashed, the
/// effective (actual, 0 while the chamber fills) solid, one colour per clutch.
static void plot_torques_and_pressures(dct_plot *p, const dct_model *m, const dct_trace *trace, dct_shift_plot_data *d,
                                       int time_col, const char *const *colors)
{
    char col[160], name[160];
    int series = 0;
    dct_plot_cmd(p, "set ylabel 'clutch torque (N m)'\nplot ");
    for (int c = 0; c < m->clutch_count; ++c) {
        snprintf(col, sizeof col, "%s_torque_nm", m->clutches[c].name);
        snprintf(name, sizeof name, "%s clutch", m->clutches[c].name);
        add_series(p, &series, d, trace, time_col, column_number(trace, col), colors[c % 8], "lw 1.5", name);
    }
    if (m->engine_body >= 0) {
        add_series(p, &series, d, trace, time_col, column_number(trace, "engine_torque_nm"), "#555555", "lw 1 dt 2",
                   "engine");
    }
    dct_plot_cmd(p, "\n");
    series = 0;
    dct_plot_cmd(p, "set tmargin at screen 0.315\nset bmargin at screen 0.07\n"
                    "set ylabel 'clutch pressure (bar)'\nset xlabel 'time (s)'\nplot ");
    // The actual pressure wide and pale, the command thin and dashed on top of it: where
    // the two agree (all but the fill) both stay visible.
    static const char *const pale[] = {"#a6cbe8", "#f0a8a8", "#b4e0b4", "#ffcc99",
                                       "#d3c1e5", "#d6bcb6", "#f5c6e6", "#cccccc"};
    for (int c = 0; c < m->clutch_count; ++c) {
        snprintf(col, sizeof col, "%s_pressure_bar", m->clutches[c].name);
        snprintf(name, sizeof name, "%s actual", m->clutches[c].name);
        add_series(p, &series, d, trace, time_col, column_number(trace, col), pale[c % 8], "lw 4", name);
        snprintf(col, sizeof col, "%s_pressure_cmd_bar", m->clutches[c].name);
        snprintf(name, sizeof name, "%s command", m->clutches[c].name);
        add_series(p, &series, d, trace, time_col, column_number(trace, col), colors[c % 8], "lw 1.5 dt 2", name);
    }
    dct_plot_cmd(p, "\n");
}

dct_plot *dct_plot_shift_script(const dct_model *m, const dct_trace *trace, const dct_sim_result *run,
                                const char *data_name, const char *title, dct_shift_plot_data *d)
{
    memset(d, 0, sizeof *d);
    snprintf(d->name, sizeof d->name, "%s", data_name);
    static const char *const colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                         "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
    dct_plot *p = dct_plot_create(SHIFT_PLOT_WIDTH_PX, SHIFT_PLOT_HEIGHT_PX);
    if (!p) {
        return NULL;
    }
    int time_col = column_number(trace, "time_s");
    double t0 = 0.0, t1 = 1.0;
    if (time_col > 0 && trace->row_count > 1) {
        t0 = dct_trace_at(trace, 0, (size_t)time_col - 1);
        t1 = dct_trace_at(trace, trace->row_count - 1, (size_t)time_col - 1);
    }
    if (!(t1 > t0)) {
        t1 = t0 + 1.0;
    }
    d->t0 = t0;
    d->t1 = t1;
    // The time axis is the trace's own span (not autoscaled): the tags are placed for it.
    dct_plot_cmd(p,
                 "set datafile separator ','\nset key at screen %.3f, graph 1 left top Left reverse\nset grid\n"
                 "set xrange [%.9g:%.9g]\nset lmargin at screen %.3f\nset rmargin at screen %.3f\n"
                 "set multiplot title %s\n",
                 panel_right + 0.015, t0, t1, panel_left, panel_right, dct_plot_label(p, title));
    phase_mark marks[PHASE_MAX];
    int n = phase_marks(m, trace, run, t0, t1, marks);
    draw_phase_marks(p, marks, n, t0, t1);
    // Panels top to bottom; the top one leaves room above for the staggered tags.
    dct_plot_cmd(p, "set tmargin at screen %.3f\nset bmargin at screen 0.645\n", n > 0 ? 0.90 : 0.93);
    plot_speeds(p, m, trace, d, time_col, colors);
    for (int k = 0; k < n; ++k) {
        dct_plot_cmd(p, "unset label %d\n", k + 1);
    }
    dct_plot_cmd(p, "unset label 99\nset tmargin at screen 0.60\nset bmargin at screen 0.365\n");
    plot_torques_and_pressures(p, m, trace, d, time_col, colors);
    dct_plot_cmd(p, "unset multiplot\n");
    if (d->failed) {
        dct_plot_destroy(p);
        dct_shift_plot_data_free(d);
        return NULL;
    }
    return p;
}

void dct_shift_plot_data_free(dct_shift_plot_data *d)
{
    free(d->xy);
    d->xy = NULL;
    d->pairs = d->capacity = 0;
}

dct_status dct_plot_shift(const dct_model *m, const dct_trace *trace, const dct_sim_result *run, const char *dir,
                          const char *png_name, const char *title, char *err, size_t err_size)
{
    // The samples go to a file of their own, made here (O_EXCL, a fresh plain name) and
    // removed after gnuplot: binary pairs that gnuplot reads without parsing text, thinned to
    // the picture's pixels, instead of the whole trace.csv once per line.
    char path[DCT_PATH_MAX];
    dct_path_join(path, sizeof path, dir, "shift_plot_data.XXXXXXXX");
    int fd = dct_path_fits(path) ? dct_create_exclusive(path, 8) : -1;
    if (fd < 0) {
        snprintf(err, err_size, "cannot create the picture's data file in '%.3000s' (%s)", dir, strerror(errno));
        return DCT_ERR_IO;
    }
    dct_shift_plot_data d;
    dct_plot *p = dct_plot_shift_script(m, trace, run, strrchr(path, '/') + 1, title, &d);
    FILE *f = p ? fdopen(fd, "wb") : NULL;
    if (!f) {
        if (p) dct_plot_destroy(p);
        dct_shift_plot_data_free(&d);
        close(fd);
        unlink(path);
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    bool written = fwrite(d.xy, 2 * sizeof(double), d.pairs, f) == d.pairs;
    written = fclose(f) == 0 && written;
    dct_shift_plot_data_free(&d);
    dct_status st = DCT_ERR_IO;
    if (!written) {
        snprintf(err, err_size, "cannot write the picture's data file '%.3000s'", path);
    } else {
        st = dct_plot_run(p, dir, png_name, err, err_size);
    }
    dct_plot_destroy(p);
    unlink(path);
    return st;
}
