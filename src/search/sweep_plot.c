// SPDX-License-Identifier: MIT
/// The maps of a grid sweep (dctcal/sweep_plot.h). Each grid point is a flat cell of its
/// own value: a 3x3 grid measured 9 points, and the picture shows 9 values, not a smooth
/// field with contours the data do not contain.
#include "dctcal/sweep_plot.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "dctcal/fsutil.h"

enum {
    SWEEP_MAX_AXIS = 256,   ///< more than --grid allows (201)
    SWEEP_COARSE_AXIS = 9,  ///< up to this many values an axis gets a tic at each
    SWEEP_DENSE_CELLS = 100 ///< above this many cells no white cell borders, smaller dots
};

/// Data file columns (1-based, gnuplot), as dct_sweep_write_grid writes them.
enum {
    COL_X0 = 1,
    COL_X1 = 2,
    COL_SHIFT_TIME = 3,
    COL_HUB_STD = 4,
    COL_FRICTION = 5,
    COL_STICK_SLIP = 6,
    COL_COST = 7,
    COL_FEASIBLE = 8,
    COL_CELL = 9 ///< x0_lo x0_hi x1_lo x1_hi
};

/// What the scripts need to know about the grid before gnuplot reads it.
typedef struct sweep_view {
    unsigned n, m;
    double x0[SWEEP_MAX_AXIS], x1[SWEEP_MAX_AXIS]; ///< the grid values of each axis
    long best;                                     ///< trial of least cost among the feasible, -1 if none
    double best_cost;
    size_t infeasible;          ///< trials not feasible (over a limit, or failed)
    bool missing[COL_COST + 1]; ///< per column: some cell has no value
    unsigned max_stick_slip;
} sweep_view;

static const dct_eval *trial(const dct_search_result *r, unsigned i, unsigned j, unsigned m)
{
    return &r->trials[(size_t)i * m + j].eval;
}

/// The value of column `col` of a trial as drawn: a failed run has no cost and no metrics.
static double cell_value(const dct_eval *e, int col)
{
    if (e->status != DCT_OK) {
        return NAN;
    }
    switch (col) {
    case COL_SHIFT_TIME:
        return e->shift_time_s;
    case COL_HUB_STD:
        return e->hub_speed_std_rpm;
    case COL_FRICTION:
        return e->friction_loss_j;
    case COL_STICK_SLIP:
        return (double)e->stick_slip_count;
    default:
        return e->cost;
    }
}

/// Cell edges of value k of an axis: half-way to its neighbours, the half-step mirrored
/// at the ends (the levels need not be evenly spaced).
static double edge_lo(const double *v, unsigned count, unsigned k)
{
    return k > 0 ? 0.5 * (v[k - 1] + v[k]) : v[0] - 0.5 * (v[1] - v[0]) * (count > 1);
}

static double edge_hi(const double *v, unsigned count, unsigned k)
{
    return k + 1 < count ? 0.5 * (v[k] + v[k + 1]) : v[k] + 0.5 * (v[k] - v[k - 1]) * (count > 1);
}

static bool make_view(const dct_search_result *r, unsigned n, unsigned m, sweep_view *v)
{
    memset(v, 0, sizeof *v);
    if (n < 2 || m < 2 || n > SWEEP_MAX_AXIS || m > SWEEP_MAX_AXIS || r->n_trials < (size_t)n * m) {
        return false;
    }
    v->n = n;
    v->m = m;
    v->best = -1;
    for (unsigned i = 0; i < n; ++i) {
        v->x0[i] = trial(r, i, 0, m)->x[0];
    }
    for (unsigned j = 0; j < m; ++j) {
        v->x1[j] = trial(r, 0, j, m)->x[1];
    }
    for (size_t k = 0; k < (size_t)n * m; ++k) {
        const dct_eval *e = &r->trials[k].eval;
        for (int col = COL_SHIFT_TIME; col <= COL_COST; ++col) {
            v->missing[col] |= !isfinite(cell_value(e, col));
        }
        if (e->status == DCT_OK && e->stick_slip_count > v->max_stick_slip) {
            v->max_stick_slip = e->stick_slip_count;
        }
        if (!e->feasible) {
            ++v->infeasible;
        } else if (isfinite(e->cost) && (v->best < 0 || e->cost < v->best_cost)) {
            v->best = (long)k;
            v->best_cost = e->cost;
        }
    }
    return true;
}

dct_status dct_sweep_write_grid(const char *path, const dct_search_result *r, unsigned n, unsigned m)
{
    sweep_view v;
    if (!make_view(r, n, m, &v)) {
        return DCT_ERR_VALUE;
    }
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    fprintf(f.fp, "# rise_rate max_pressure shift_time_s hub_std_rpm friction_loss_J stick_slip cost feasible "
                  "rise_rate_lo rise_rate_hi max_pressure_lo max_pressure_hi\n");
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < m; ++j) {
            const dct_eval *e = trial(r, i, j, m);
            fprintf(f.fp, "%.6g %.6g", e->x[0], e->x[1]);
            for (int col = COL_SHIFT_TIME; col <= COL_COST; ++col) {
                double x = cell_value(e, col);
                fprintf(f.fp, isfinite(x) ? " %.6g" : " nan", x);
            }
            fprintf(f.fp, " %d %.6g %.6g %.6g %.6g\n", e->feasible ? 1 : 0, edge_lo(v.x0, n, i), edge_hi(v.x0, n, i),
                    edge_lo(v.x1, m, j), edge_hi(v.x1, m, j));
        }
        fprintf(f.fp, "\n");
    }
    return dct_atomic_commit(&f);
}

/// Tics on the grid values of a coarse axis (every cell's centre named), automatic on a
/// dense one.
static void axis_tics(dct_plot *p, const char *axis, const double *values, unsigned count)
{
    if (count > SWEEP_COARSE_AXIS) {
        dct_plot_cmd(p, "set %stics autofreq\n", axis);
        return;
    }
    dct_plot_cmd(p, "set %stics (", axis);
    for (unsigned k = 0; k < count; ++k) {
        dct_plot_cmd(p, "%s%.6g", k ? ", " : "", values[k]);
    }
    dct_plot_cmd(p, ")\n");
}

/// Axes, palette and the optimum's datablock: what every map of the grid shares.
static void common_setup(dct_plot *p, const sweep_view *v)
{
    dct_plot_cmd(p,
                 "set xlabel 'rise rate (bar/s)'\nset ylabel 'max pressure (bar)'\n"
                 "set xrange [%.9g:%.9g]\nset yrange [%.9g:%.9g]\nset tics out\nunset grid\n"
                 "set key below horizontal maxrows 1 font ',9' samplen 2\nset style textbox opaque noborder\n",
                 edge_lo(v->x0, v->n, 0), edge_hi(v->x0, v->n, v->n - 1), edge_lo(v->x1, v->m, 0),
                 edge_hi(v->x1, v->m, v->m - 1));
    axis_tics(p, "x", v->x0, v->n);
    axis_tics(p, "y", v->x1, v->m);
}

/// viridis (perceptually even, readable in grey): its anchors, and as a gnuplot palette.
static const double viridis_rgb[5][3] = {
    {0x44, 0x01, 0x54}, {0x3b, 0x52, 0x8b}, {0x21, 0x91, 0x8c}, {0x5e, 0xc9, 0x62}, {0xfd, 0xe7, 0x25}};
#define VIRIDIS "(0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')"

/// One flat colour per integer 0..top (viridis sampled at top + 1 points), each over
/// [k - 0.5, k + 0.5) of the colour box, a tic at each integer (every step-th above 10).
static void discrete_palette(dct_plot *p, unsigned top)
{
    dct_plot_cmd(p, "set palette defined (");
    for (unsigned k = 0; k <= top; ++k) {
        double f = 4.0 * (double)k / (double)top;
        int a = f >= 4.0 ? 3 : (int)f;
        double w = f - a;
        int rgb[3];
        for (int c = 0; c < 3; ++c) {
            rgb[c] = (int)lround((1.0 - w) * viridis_rgb[a][c] + w * viridis_rgb[a + 1][c]);
        }
        // Two stops of one colour per step: the palette jumps at the half-integers.
        dct_plot_cmd(p, "%s%u '#%02x%02x%02x', %u '#%02x%02x%02x'", k ? ", " : "", k, rgb[0], rgb[1], rgb[2], k + 1,
                     rgb[0], rgb[1], rgb[2]);
    }
    unsigned step = top > 10 ? (top + 9) / 10 : 1;
    dct_plot_cmd(p, ")\nset cbrange [-0.5:%u.5]\nset cbtics 0, %u, %u\n", top, step, top);
}

/// One map (title: constant text, or NULL to keep the caller's): the cells of column `col` in colour (a cell without a value grey), the
/// infeasible cells hatched, every grid point a dot, the optimum a red ring. A count gets
/// one colour per integer (`discrete`); the others a continuous scale.
static void draw_map(dct_plot *p, const sweep_view *v, const dct_search_result *r, int col, const char *title,
                     const char *cblabel, bool discrete)
{
    if (title) { // NULL: the caller set the title
        dct_plot_cmd(p, "set title '%s'\n", title);
    }
    dct_plot_cmd(p, "set cblabel '%s'\n", cblabel);
    if (discrete) {
        discrete_palette(p, v->max_stick_slip > 0 ? v->max_stick_slip : 1); // at least two colours: 0 and 1
    } else {
        dct_plot_cmd(p, "set palette defined %s\nset autoscale cb\nset cbtics autofreq\n", VIRIDIS);
    }
    bool dense = (size_t)v->n * v->m > SWEEP_DENSE_CELLS;
    const char *border = dense ? "noborder" : "border lc rgb '#ffffff'";
    dct_plot_cmd(p, "plot '%s' using 1:2:%d:%d:%d:%d with boxxyerror fs solid 1.0 %s fc rgb '#a0a0a0' %s, ",
                 DCT_SWEEP_GRID_DAT, COL_CELL, COL_CELL + 1, COL_CELL + 2, COL_CELL + 3, border,
                 v->missing[col] ? "title 'no value'" : "notitle");
    dct_plot_cmd(p, "'' using 1:2:%d:%d:%d:%d:%d with boxxyerror fs solid 1.0 %s fc palette notitle", COL_CELL,
                 COL_CELL + 1, COL_CELL + 2, COL_CELL + 3, col, border);
    if (v->infeasible > 0) {
        // Washed out (half-transparent white), then hatched black: the hatch shows on the
        // darkest colour too, and the feasible cells stand out.
        static const char *const cell = ", '' using ($%d == 0 ? $1 : NaN):2:%d:%d:%d:%d with boxxyerror fs %s";
        dct_plot_cmd(p, cell, COL_FEASIBLE, COL_CELL, COL_CELL + 1, COL_CELL + 2, COL_CELL + 3,
                     "transparent solid 0.5 noborder fc rgb '#ffffff' notitle");
        dct_plot_cmd(p, cell, COL_FEASIBLE, COL_CELL, COL_CELL + 1, COL_CELL + 2, COL_CELL + 3,
                     "transparent pattern 4 border lc rgb '#000000' fc rgb '#000000' title 'infeasible'");
    }
    dct_plot_cmd(p, ", '' using 1:2 with points pt 7 ps %s lc rgb '#000000' title 'grid point'", dense ? "0.3" : "0.7");
    if (!dense) { // the measured value under its point, on a white box: readable on any colour
        dct_plot_cmd(p,
                     ", '' using 1:2:(valid(%d) ? sprintf('%s', $%d) : 'none') with labels boxed offset 0,-1.4 "
                     "font ',9' notitle",
                     col, discrete ? "%.0f" : "%.4g", col);
    }
    if (v->best >= 0) {
        const dct_eval *e = &r->trials[v->best].eval;
        dct_plot_cmd(p,
                     ", '+' using (%.9g):(%.9g) every ::0::0 with points pt 6 ps 3 lw 3 lc rgb '#e41a1c' "
                     "title 'optimum'",
                     e->x[0], e->x[1]);
    }
    dct_plot_cmd(p, "\n");
}

/// Places the next map in column `c`, row `r` of a 2 x 2 page, by fixed margins: each
/// map's colour box and its label stay clear of the neighbour's axis label, and the key
/// below each map clear of the row underneath.
static void panel_at(dct_plot *p, int c, int r)
{
    dct_plot_cmd(p, "set lmargin at screen %.3f\nset rmargin at screen %.3f\n", 0.5 * c + 0.065, 0.5 * c + 0.375);
    dct_plot_cmd(p, "set tmargin at screen %.3f\nset bmargin at screen %.3f\n", r ? 0.435 : 0.9, r ? 0.11 : 0.575);
    dct_plot_cmd(p, "set key at screen %.3f, screen %.3f center top horizontal maxcols 4 maxrows 1\n", 0.5 * c + 0.22,
                 r ? 0.05 : 0.515);
}

/// The last lines of a title (a gnuplot "\n" between them): where the optimum is, or that
/// there is none; how many points are infeasible; whether some have no value.
static void optimum_line(const sweep_view *v, const dct_search_result *r, char *out, size_t out_size)
{
    int len;
    if (v->best < 0) {
        len = snprintf(out, out_size, "no feasible grid point (%zu of %u over a limit, or the run failed)",
                       v->infeasible, v->n * v->m);
    } else {
        const dct_eval *e = &r->trials[v->best].eval;
        len = snprintf(out, out_size,
                       "optimum (least cost of the feasible): %.4g bar/s, %.4g bar, cost %.4g\\n%zu of %u grid "
                       "points infeasible (over a limit, or the run failed)",
                       e->x[0], e->x[1], e->cost, v->infeasible, v->n * v->m);
    }
    bool missing = false;
    for (int col = COL_SHIFT_TIME; col <= COL_COST; ++col) {
        missing |= v->missing[col];
    }
    if (missing && len > 0 && (size_t)len < out_size) {
        snprintf(out + len, out_size - (size_t)len, "; grey: no value (failed or not synchronised)");
    }
}

dct_plot *dct_sweep_metrics_script(const dct_search_result *r, unsigned n, unsigned m, const char *title)
{
    sweep_view v;
    dct_plot *p = dct_plot_create(1300, 1100);
    if (!p || !make_view(r, n, m, &v)) {
        dct_plot_destroy(p);
        return NULL;
    }
    char line[300];
    optimum_line(&v, r, line, sizeof line);
    dct_plot_cmd(p, "set multiplot title %s . \"\\n%s\"\n", dct_plot_label(p, title), line);
    common_setup(p, &v);
    panel_at(p, 0, 0);
    draw_map(p, &v, r, COL_SHIFT_TIME, "(a) shift time", "shift time (s)", false);
    panel_at(p, 1, 0);
    draw_map(p, &v, r, COL_HUB_STD, "(b) hub speed std", "hub speed std (rpm)", false);
    panel_at(p, 0, 1);
    draw_map(p, &v, r, COL_FRICTION, "(c) friction loss", "friction loss (J)", false);
    panel_at(p, 1, 1);
    draw_map(p, &v, r, COL_STICK_SLIP, "(d) stick-slip count", "stick-slip events (count)", true);
    dct_plot_cmd(p, "unset multiplot\n");
    return p;
}

dct_plot *dct_sweep_cost_script(const dct_search_result *r, unsigned n, unsigned m, const char *title)
{
    sweep_view v;
    dct_plot *p = dct_plot_create(850, 760);
    if (!p || !make_view(r, n, m, &v)) {
        dct_plot_destroy(p);
        return NULL;
    }
    char line[300];
    optimum_line(&v, r, line, sizeof line);
    dct_plot_cmd(p, "set title %s . \"\\n%s\"\n", dct_plot_label(p, title), line);
    common_setup(p, &v);
    dct_plot_cmd(p, "set bmargin 6\n"); // the key under the axis label, clear of it
    draw_map(p, &v, r, COL_COST, NULL, "cost (dimensionless)", false);
    return p;
}

dct_status dct_sweep_plots(const char *dir, const dct_search_result *r, unsigned n, unsigned m, const char *title,
                           char *err, size_t err_size)
{
    char path[DCT_PATH_MAX];
    if (!dct_path_fits(dct_path_join(path, sizeof path, dir, DCT_SWEEP_GRID_DAT))) {
        snprintf(err, err_size, "the path of %s is too long", DCT_SWEEP_GRID_DAT);
        return DCT_ERR_IO;
    }
    dct_status st = dct_sweep_write_grid(path, r, n, m);
    if (st != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", DCT_SWEEP_GRID_DAT);
        return DCT_ERR_IO;
    }
    char cost_title[600];
    snprintf(cost_title, sizeof cost_title, "cost, %s", title);
    dct_plot *p = dct_sweep_metrics_script(r, n, m, title);
    st = p ? dct_plot_run(p, dir, "sweep_metrics.png", err, err_size) : DCT_ERR_NOMEM;
    dct_plot_destroy(p);
    if (st == DCT_OK) {
        p = dct_sweep_cost_script(r, n, m, cost_title);
        st = p ? dct_plot_run(p, dir, "sweep_cost.png", err, err_size) : DCT_ERR_NOMEM;
        dct_plot_destroy(p);
    }
    if (st == DCT_ERR_NOMEM) {
        snprintf(err, err_size, "out of memory drawing the sweep maps");
    }
    return st;
}
