// SPDX-License-Identifier: MIT
/// The calibration's own pictures (dctcal/tables_report.h): the maps as curves over life
/// and the Pareto view of a stage's search. Data go to gnuplot as numeric datablocks in
/// the script; every text from input goes through dct_plot_label (dctcal/plot.h).
#include "dctcal/tables_report.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dctcal/fsutil.h"
#include "dctcal/plot.h"
#include "tables/tables_flags.h"

/// One colour per torque level (cycled); red is kept for the findings.
static const char *const level_colors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd",
                                           "#8c564b", "#e377c2", "#17becf", "#7f7f7f"};
#define LEVEL_COLOR(l) level_colors[(l) % (sizeof level_colors / sizeof level_colors[0])]
#define FINDING_COLOR  "#d62728"

/// Splits png_path into its folder and a plain file name (the only names a script may
/// write, dctcal/plot.h).
static dct_status split_png_path(const char *png_path, char *dir, size_t dir_size, const char **name, char *msg,
                                 size_t msg_size)
{
    const char *slash = png_path ? strrchr(png_path, '/') : NULL;
    *name = slash ? slash + 1 : png_path;
    if (!png_path || !dct_plot_plain_name(*name)) {
        dct_tables_msg(msg, msg_size, "picture path '%s': the file name must be a plain name ([A-Za-z0-9_.-])",
                       png_path ? png_path : "(null)");
        return DCT_ERR_VALUE;
    }
    size_t n = slash ? (size_t)(slash - png_path) : 0;
    if (n + 2 > dir_size) {
        dct_tables_msg(msg, msg_size, "picture path '%.200s...': too long", png_path);
        return DCT_ERR_IO;
    }
    if (!slash) {
        strcpy(dir, ".");
    } else if (n == 0) {
        strcpy(dir, "/");
    } else {
        memcpy(dir, png_path, n);
        dir[n] = '\0';
    }
    return DCT_OK;
}

/// Runs the script; the PNG's mode follows the umask like every output (0644 under 022,
/// dct_plot_run, docs/outputs.md).
static dct_status run_plot(dct_plot *p, const char *dir, const char *name, const char *png_path, char *msg,
                           size_t msg_size)
{
    char err[1024];
    dct_status st = dct_plot_run(p, dir, name, err, sizeof err);
    if (st != DCT_OK) {
        dct_tables_msg(msg, msg_size, "%s", err);
        return st;
    }
    dct_tables_msg(msg, msg_size, "wrote %s", png_path);
    return DCT_OK;
}

/// "130 N m" for the legend and titles.
static void torque_text(char *out, size_t size, const dct_tables_level *lv)
{
    snprintf(out, size, "%g N m", lv->input_torque_nm);
}

// ---------------------------------------------------------------------------------------
// Curves over life

/// Columns of $D<l>: life (1000 km), rise rate, max pressure, best rise rate, best max
/// pressure. $S<l>: the bounds of each life row as a step line that holds from midway
/// to the previous point to midway to the next (columns: life, rise-rate min, max,
/// max-pressure min, max), so each point is read against its own bound.
static void life_datablocks(dct_plot *p, const dct_tables *t, size_t l)
{
    const dct_tables_row *r = &t->life_rows[l * t->life_count];
    const size_t n = t->life_count;
    dct_plot_cmd(p, "$D%zu << EOD\n", l);
    for (size_t i = 0; i < n; ++i) {
        dct_plot_cmd(p, "%.10g %.10g %.10g %.10g %.10g\n", r[i].life_km / 1000.0, r[i].rise_rate_bar_per_s,
                     r[i].max_pressure_bar, r[i].best_rise_rate_bar_per_s, r[i].best_max_pressure_bar);
    }
    dct_plot_cmd(p, "EOD\n$S%zu << EOD\n", l);
    for (size_t i = 0; i < n; ++i) {
        const dct_tables_bounds *b = &r[i].bounds;
        double x[2] = {i > 0 ? 0.5 * (r[i - 1].life_km + r[i].life_km) : r[i].life_km,
                       i + 1 < n ? 0.5 * (r[i].life_km + r[i + 1].life_km) : r[i].life_km};
        for (int k = 0; k < 2; ++k) {
            dct_plot_cmd(p, "%.10g %.10g %.10g %.10g %.10g\n", x[k] / 1000.0, b->rise_rate_min_bar_per_s,
                         b->rise_rate_max_bar_per_s, b->max_pressure_min_bar, b->max_pressure_max_bar);
        }
    }
    dct_plot_cmd(p, "EOD\n");
}

/// Datablock `name` with (life in 1000 km, value) of every entry whose life flags meet
/// `mask`; returns how many.
static size_t flag_datablock(dct_plot *p, const dct_tables *t, const char *name, unsigned mask, bool rise_rate)
{
    size_t count = 0;
    dct_plot_cmd(p, "%s << EOD\n", name);
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            const dct_tables_row *r = &t->life_rows[l * t->life_count + i];
            if (dct_tables_life_flags(t, l, i) & mask) {
                dct_plot_cmd(p, "%.10g %.10g\n", r->life_km / 1000.0,
                             rise_rate ? r->rise_rate_bar_per_s : r->max_pressure_bar);
                ++count;
            }
        }
    }
    dct_plot_cmd(p, "EOD\n");
    return count;
}

/// Bound column `col` (2..5 of $S<l>) of the life rows: the same value on every row of
/// every level, so one grey line says it all.
static bool bound_shared(const dct_tables *t, int col)
{
    double first = NAN;
    for (size_t k = 0; k < t->level_count * t->life_count; ++k) {
        const dct_tables_bounds *b = &t->life_rows[k].bounds;
        double v = col == 2   ? b->rise_rate_min_bar_per_s
                   : col == 3 ? b->rise_rate_max_bar_per_s
                   : col == 4 ? b->max_pressure_min_bar
                              : b->max_pressure_max_bar;
        if (k == 0) first = v;
        if (v != first) return false;
    }
    return true;
}

/// One panel: value column `col` (2 rise rate, 3 max pressure), bound columns lo/hi, the
/// flag datablocks prefix ('R' or 'P') and their counts (bound, cost, infeasible).
static void life_panel(dct_plot *p, const dct_tables *t, int col, int lo, int hi, char prefix, const size_t counts[3],
                       const char *bound_title)
{
    dct_plot_cmd(p, "plot ");
    const int bound_cols[2] = {lo, hi};
    for (int k = 0; k < 2; ++k) {
        if (bound_shared(t, bound_cols[k])) {
            dct_plot_cmd(p, "$S0 using 1:%d with lines dt 2 lw 1.5 lc rgb '#555555' notitle, ", bound_cols[k]);
            continue;
        }
        for (size_t l = 0; l < t->level_count; ++l) {
            dct_plot_cmd(p, "$S%zu using 1:%d with lines dt 2 lw 1.2 lc rgb '%s' notitle, ", l, bound_cols[k],
                         LEVEL_COLOR(l));
        }
    }
    char text[64];
    for (size_t l = 0; l < t->level_count; ++l) {
        torque_text(text, sizeof text, &t->levels[l]);
        dct_plot_cmd(p,
                     "$D%zu using 1:%d:(0):($%d-$%d) with vectors nohead lw 1 lc rgb '%s' notitle, "
                     "$D%zu using 1:%d with points pt 6 ps 1.0 lw 1 lc rgb '%s' notitle, "
                     "$D%zu using 1:%d with linespoints pt 7 ps 1.1 lw 2 lc rgb '%s' title %s, ",
                     l, col, col + 2, col, LEVEL_COLOR(l), l, col + 2, LEVEL_COLOR(l), l, col, LEVEL_COLOR(l),
                     dct_plot_label(p, text));
    }
    if (counts[0]) {
        dct_plot_cmd(p, "$%cB using 1:2 with points pt 6 ps 2.8 lw 2 lc rgb '%s' title 'on a search bound', ", prefix,
                     FINDING_COLOR);
    }
    if (counts[1]) {
        dct_plot_cmd(p, "$%cC using 1:2 with points pt 4 ps 2.4 lw 2 lc rgb '%s' title 'cost > %.2f x best', ", prefix,
                     FINDING_COLOR, DCT_TABLES_ENTRY_COST_RATIO);
    }
    if (counts[2]) {
        dct_plot_cmd(p, "$%cI using 1:2 with points pt 2 ps 2.4 lw 2 lc rgb 'black' title 'infeasible', ", prefix);
    }
    dct_plot_cmd(p,
                 "keyentry with points pt 6 ps 1.0 lc rgb 'black' title 'best point found for the entry', "
                 "keyentry with lines dt 2 lw 1.5 lc rgb '#555555' title %s\n",
                 dct_plot_label(p, bound_title));
}

/// Panel title: what is marked, or that nothing is.
static void panel_title(dct_plot *p, const char *what, const size_t counts[3])
{
    char text[256];
    size_t n = counts[0] + counts[1] + counts[2];
    if (n == 0) {
        snprintf(text, sizeof text, "%s: no entry on a bound, above %.2f x its best cost or infeasible", what,
                 DCT_TABLES_ENTRY_COST_RATIO);
    } else {
        snprintf(text, sizeof text, "%s: %zu on a bound, %zu above %.2f x best cost, %zu infeasible (marked)", what,
                 counts[0], counts[1], DCT_TABLES_ENTRY_COST_RATIO, counts[2]);
    }
    dct_plot_cmd(p, "set title %s\n", dct_plot_label(p, text));
}

dct_status dct_tables_plot_life(const dct_tables *t, const char *png_path, char *msg, size_t msg_size)
{
    char dir[DCT_PATH_MAX];
    const char *name;
    dct_status st = split_png_path(png_path, dir, sizeof dir, &name, msg, msg_size);
    if (st == DCT_OK) st = dct_tables_view_ok(t, png_path, msg, msg_size);
    if (st != DCT_OK) return st;
    dct_plot *p = dct_plot_create(1250, 950);
    if (!p) {
        dct_tables_msg(msg, msg_size, "out of memory drawing '%s'", png_path);
        return DCT_ERR_NOMEM;
    }
    for (size_t l = 0; l < t->level_count; ++l) life_datablocks(p, t, l);
    size_t rr[3], pm[3];
    rr[0] = flag_datablock(p, t, "$RB", DCT_TF_RR_LOWER | DCT_TF_RR_UPPER, true);
    rr[1] = flag_datablock(p, t, "$RC", DCT_TF_COST, true);
    rr[2] = flag_datablock(p, t, "$RI", DCT_TF_INFEASIBLE, true);
    pm[0] = flag_datablock(p, t, "$PB", DCT_TF_PM_LOWER | DCT_TF_PM_UPPER, false);
    pm[1] = flag_datablock(p, t, "$PC", DCT_TF_COST, false);
    pm[2] = flag_datablock(p, t, "$PI", DCT_TF_INFEASIBLE, false);

    char title[512];
    snprintf(title, sizeof title, "%s: calibration maps over clutch life, one curve per input torque", t->problem);
    // Fixed margins: both panels get the same plot width whatever their keys hold.
    dct_plot_cmd(p,
                 "set multiplot layout 2,1 title %s font 'sans,12'\n"
                 "set lmargin at screen 0.07\nset rmargin at screen 0.72\n"
                 "set key vertical Left reverse spacing 1.15 samplen 2.5\n"
                 "set grid\nset autoscale xfix\nset offsets graph 0.03, graph 0.03, graph 0.06, graph 0.06\n"
                 "set xlabel 'clutch life (1000 km)'\n",
                 dct_plot_label(p, title));
    dct_plot_cmd(
        p, "set tmargin at screen 0.90\nset bmargin at screen 0.53\nset key at screen 0.74, screen 0.90 left top\n");
    panel_title(p, "on-coming pressure rise rate", rr);
    dct_plot_cmd(p, "set ylabel 'rise rate (bar/s)'\n");
    life_panel(p, t, 2, 2, 3, 'R', rr, "search bounds");
    dct_plot_cmd(
        p, "set tmargin at screen 0.44\nset bmargin at screen 0.07\nset key at screen 0.74, screen 0.44 left top\n");
    panel_title(p, "on-coming maximum pressure", pm);
    dct_plot_cmd(p, "set ylabel 'maximum pressure (bar)'\n");
    life_panel(p, t, 3, 4, 5, 'P', pm, "bounds (lower: reserve or problem)");
    dct_plot_cmd(p, "unset multiplot\n");
    st = run_plot(p, dir, name, png_path, msg, msg_size);
    dct_plot_destroy(p);
    return st;
}

// ---------------------------------------------------------------------------------------
// Pareto view of one stage

static bool drawable(const dct_eval *e)
{
    return isfinite(e->friction_loss_j) && isfinite(e->hub_speed_std_rpm);
}

static int by_loss_then_std(const void *a, const void *b)
{
    const dct_eval *x = *(const dct_eval *const *)a, *y = *(const dct_eval *const *)b;
    if (x->friction_loss_j != y->friction_loss_j) return x->friction_loss_j < y->friction_loss_j ? -1 : 1;
    if (x->hub_speed_std_rpm != y->hub_speed_std_rpm) return x->hub_speed_std_rpm < y->hub_speed_std_rpm ? -1 : 1;
    return 0;
}

/// Datablock $F<l> (front): the feasible evaluations no other feasible one beats in both
/// friction loss and hub std, in order of loss. Returns false when out of memory.
static bool front_datablock(dct_plot *p, size_t l, const dct_eval *evals, size_t n)
{
    const dct_eval **order = malloc((n ? n : 1) * sizeof *order);
    if (!order) return false;
    size_t m = 0;
    for (size_t k = 0; k < n; ++k) {
        if (evals[k].feasible && drawable(&evals[k])) order[m++] = &evals[k];
    }
    qsort(order, m, sizeof *order, by_loss_then_std);
    dct_plot_cmd(p, "$F%zu << EOD\n", l);
    double best_std = INFINITY;
    for (size_t k = 0; k < m; ++k) {
        if (order[k]->hub_speed_std_rpm < best_std) { // sorted by loss: lower std = not dominated
            best_std = order[k]->hub_speed_std_rpm;
            dct_plot_cmd(p, "%.10g %.10g\n", order[k]->friction_loss_j, order[k]->hub_speed_std_rpm);
        }
    }
    dct_plot_cmd(p, "EOD\n");
    free(order);
    return true;
}

typedef struct pareto_counts {
    size_t feasible, infeasible, failed;
    const dct_eval *lowest; ///< lowest-cost feasible evaluation, NULL if none
} pareto_counts;

/// Datablocks $G<l> (feasible: loss, std, shift time), $X<l> (infeasible: loss, std),
/// $C<l> (the table's point), $B<l> (lowest-cost feasible evaluation).
static pareto_counts eval_datablocks(dct_plot *p, size_t l, const dct_eval *evals, size_t n, const dct_tables_row *row)
{
    pareto_counts c = {0, 0, 0, NULL};
    dct_plot_cmd(p, "$G%zu << EOD\n", l);
    for (size_t k = 0; k < n; ++k) {
        const dct_eval *e = &evals[k];
        if (!drawable(e)) {
            ++c.failed;
        } else if (e->feasible) {
            ++c.feasible;
            dct_plot_cmd(p, "%.10g %.10g %.10g\n", e->friction_loss_j, e->hub_speed_std_rpm, e->shift_time_s);
            if (isfinite(e->cost) && (!c.lowest || e->cost < c.lowest->cost)) c.lowest = e;
        }
    }
    dct_plot_cmd(p, "EOD\n$X%zu << EOD\n", l);
    for (size_t k = 0; k < n; ++k) {
        const dct_eval *e = &evals[k];
        if (drawable(e) && !e->feasible) {
            ++c.infeasible;
            dct_plot_cmd(p, "%.10g %.10g\n", e->friction_loss_j, e->hub_speed_std_rpm);
        }
    }
    dct_plot_cmd(p, "EOD\n$C%zu << EOD\n%.10g %.10g\nEOD\n", l, row->friction_loss_j, row->hub_speed_std_rpm);
    if (c.lowest) {
        dct_plot_cmd(p, "$B%zu << EOD\n%.10g %.10g\nEOD\n", l, c.lowest->friction_loss_j, c.lowest->hub_speed_std_rpm);
    }
    return c;
}

/// The shift-time colour range over every level's feasible evaluations (one scale for
/// all panels), widened when degenerate.
static void shift_time_range(const dct_eval *const *evals, const size_t *counts, size_t levels, double *lo, double *hi)
{
    *lo = INFINITY;
    *hi = -INFINITY;
    for (size_t l = 0; l < levels; ++l) {
        for (size_t k = 0; k < counts[l]; ++k) {
            const dct_eval *e = &evals[l][k];
            if (e->feasible && drawable(e) && isfinite(e->shift_time_s)) {
                *lo = fmin(*lo, e->shift_time_s);
                *hi = fmax(*hi, e->shift_time_s);
            }
        }
    }
    if (!(*lo <= *hi)) {
        *lo = 0.0;
        *hi = 1.0;
    } else if (*hi - *lo < 1e-6 * fmax(1.0, fabs(*hi))) {
        *lo -= 0.05 * fmax(1e-3, fabs(*lo));
        *hi += 0.05 * fmax(1e-3, fabs(*hi));
    }
}

/// Pixel layout of the Pareto picture: panels of PANEL_W x PANEL_H, a title band on top,
/// a legend band at the bottom, the colour box on the right.
/// The legend band: a row of five entries fits under three panels, two rows under two,
/// three under one.
static size_t legend_px(size_t cols)
{
    return cols >= 3 ? 60 : cols == 2 ? 85 : 115;
}

enum {
    PANEL_W_PX = 480,
    PANEL_H_PX = 430,
    TITLE_PX = 50,
    CBOX_PX = 130,
    PANEL_LEFT_PX = 80,   ///< y tics and label
    PANEL_RIGHT_PX = 20,  ///< gap to the next panel
    PANEL_TOP_PX = 45,    ///< two title lines
    PANEL_BOTTOM_PX = 60, ///< x tics and label
};

/// One level's panel at its place in the grid (fixed margins, so the panels are equal
/// and the common legend and colour box fit around them whatever the level count).
static void pareto_panel(dct_plot *p, const dct_tables *t, size_t l, const pareto_counts *c, size_t cols, size_t rows)
{
    const double width = (double)(PANEL_W_PX * cols + CBOX_PX),
                 height = (double)(PANEL_H_PX * rows + TITLE_PX + legend_px(cols));
    const double x0 = (double)(PANEL_W_PX * (l % cols)), y0 = (double)(TITLE_PX + PANEL_H_PX * (l / cols));
    dct_plot_cmd(p, "set lmargin at screen %.4f\nset rmargin at screen %.4f\n", (x0 + PANEL_LEFT_PX) / width,
                 (x0 + PANEL_W_PX - PANEL_RIGHT_PX) / width);
    dct_plot_cmd(p, "set tmargin at screen %.4f\nset bmargin at screen %.4f\n", 1.0 - (y0 + PANEL_TOP_PX) / height,
                 1.0 - (y0 + PANEL_H_PX - PANEL_BOTTOM_PX) / height);
    // Two title lines: the level, then what its search gave.
    char level[128], counts[160];
    snprintf(level, sizeof level, "%g N m (throttle %.2f)", t->levels[l].input_torque_nm, t->levels[l].throttle);
    snprintf(counts, sizeof counts, "%zu feasible, %zu infeasible evaluations", c->feasible, c->infeasible);
    if (c->failed) {
        size_t n = strlen(counts);
        snprintf(counts + n, sizeof counts - n, ", %zu failed (not drawn)", c->failed);
    }
    const char *level_ref = dct_plot_label(p, level);
    dct_plot_cmd(p, "set title %s.\"\\n\".%s\n", level_ref, dct_plot_label(p, counts));
    // The colour box once, right of the panels, as tall as the top row's plot area.
    if (l == 0) {
        dct_plot_cmd(p, "set colorbox user origin screen %.4f, screen %.4f size screen %.4f, screen %.4f\n",
                     ((double)(PANEL_W_PX * cols) + 25.0) / width,
                     1.0 - (TITLE_PX + PANEL_H_PX - PANEL_BOTTOM_PX) / height, 22.0 / width,
                     (PANEL_H_PX - PANEL_TOP_PX - PANEL_BOTTOM_PX) / height);
    } else {
        dct_plot_cmd(p, "unset colorbox\n");
    }
    dct_plot_cmd(p, "plot ");
    if (c->infeasible) dct_plot_cmd(p, "$X%zu using 1:2 with points pt 2 ps 0.9 lc rgb '#a0a0a0' notitle, ", l);
    if (c->feasible) {
        dct_plot_cmd(p,
                     "$G%zu using 1:2:3 with points pt 7 ps 0.9 lc palette notitle, "
                     "$F%zu using 1:2 with lines lw 2 lc rgb 'black' notitle, ",
                     l, l);
    }
    if (c->lowest) dct_plot_cmd(p, "$B%zu using 1:2 with points pt 6 ps 2.6 lw 2 lc rgb 'black' notitle, ", l);
    dct_plot_cmd(p, "$C%zu using 1:2 with points pt 13 ps 3.2 lc rgb '%s' notitle\n", l, FINDING_COLOR);
}

/// The legend, once for all panels, as a row across the bottom (a key inside a panel is
/// as narrow as the panel).
static void pareto_legend(dct_plot *p, size_t cols, size_t rows)
{
    const double height = (double)(PANEL_H_PX * rows + TITLE_PX + legend_px(cols));
    dct_plot_cmd(p,
                 "set lmargin at screen 0.02\nset rmargin at screen 0.98\nset bmargin at screen 0.0\n"
                 "set tmargin at screen %.4f\nunset border\nunset tics\nunset xlabel\nunset ylabel\n"
                 "unset title\nunset grid\nunset colorbox\nset xrange [0:1]\nset yrange [0:1]\n"
                 "set key inside center center horizontal Left reverse samplen 1.5 width 2\n"
                 "plot NaN notitle, "
                 "keyentry with points pt 7 ps 0.9 lc rgb '#21918c' title 'feasible evaluation (colour: shift time)', "
                 "keyentry with points pt 2 ps 0.9 lc rgb '#a0a0a0' title 'infeasible', "
                 "keyentry with lines lw 2 lc rgb 'black' title 'non-dominated front of the feasible', "
                 "keyentry with points pt 6 ps 2.6 lw 2 lc rgb 'black' title 'lowest-cost evaluation', "
                 "keyentry with points pt 13 ps 3.2 lc rgb '" FINDING_COLOR "' title 'the table (stage row)'\n",
                 (double)legend_px(cols) / height);
}

dct_status dct_tables_plot_pareto(const dct_tables *t, size_t stage_index, const dct_eval *const *evals,
                                  const size_t *eval_counts, const char *png_path, char *msg, size_t msg_size)
{
    char dir[DCT_PATH_MAX];
    const char *name;
    dct_status st = split_png_path(png_path, dir, sizeof dir, &name, msg, msg_size);
    if (st == DCT_OK) st = dct_tables_view_ok(t, png_path, msg, msg_size);
    if (st != DCT_OK) return st;
    if (stage_index >= t->stage_count || !evals || !eval_counts) {
        dct_tables_msg(msg, msg_size, "%s: stage %zu of %zu, or no evaluations given", png_path, stage_index,
                       t->stage_count);
        return DCT_ERR_VALUE;
    }
    for (size_t l = 0; l < t->level_count; ++l) {
        if (eval_counts[l] > 0 && !evals[l]) {
            dct_tables_msg(msg, msg_size, "%s: level %zu has %zu evaluations but no array", png_path, l,
                           eval_counts[l]);
            return DCT_ERR_VALUE;
        }
    }
    const size_t cols = t->level_count < 3 ? t->level_count : 3, rows = (t->level_count + cols - 1) / cols;
    dct_plot *p =
        dct_plot_create((int)(PANEL_W_PX * cols + CBOX_PX), (int)(PANEL_H_PX * rows + TITLE_PX + legend_px(cols)));
    if (!p) {
        dct_tables_msg(msg, msg_size, "out of memory drawing '%s'", png_path);
        return DCT_ERR_NOMEM;
    }
    const char *stage = t->stage_rows[stage_index].stage;
    char title[512];
    snprintf(title, sizeof title, "%s, stage %s: hub speed std against friction loss of every evaluation", t->problem,
             stage ? stage : "?");
    double cb_lo, cb_hi;
    shift_time_range(evals, eval_counts, t->level_count, &cb_lo, &cb_hi);
    dct_plot_cmd(p,
                 "set multiplot title %s font 'sans,12'\nset grid\nset offsets graph 0.04, graph 0.04, graph 0.06, "
                 "graph 0.06\nset xlabel 'friction loss (J)'\nset ylabel 'hub speed std (rpm)'\n"
                 "set palette defined (0 '#440154', 0.25 '#3b528b', 0.5 '#21918c', 0.75 '#5ec962', 1 '#c8e020')\n"
                 "set cbrange [%.10g:%.10g]\nset cblabel 'shift time, s'\nunset key\n",
                 dct_plot_label(p, title), cb_lo, cb_hi);
    bool ok = true;
    for (size_t l = 0; l < t->level_count && ok; ++l) {
        const dct_tables_row *row = &t->stage_rows[l * t->stage_count + stage_index];
        pareto_counts c = eval_datablocks(p, l, evals[l], eval_counts[l], row);
        ok = front_datablock(p, l, evals[l], eval_counts[l]);
        pareto_panel(p, t, l, &c, cols, rows);
    }
    pareto_legend(p, cols, rows);
    dct_plot_cmd(p, "unset multiplot\n");
    st = ok ? run_plot(p, dir, name, png_path, msg, msg_size) : DCT_ERR_NOMEM;
    if (!ok) dct_tables_msg(msg, msg_size, "out of memory drawing '%s'", png_path);
    dct_plot_destroy(p);
    return st;
}
