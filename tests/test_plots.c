// SPDX-License-Identifier: MIT
/// The pictures: their file mode, the sweep maps' script (flat cells, marks, discrete
/// count palette) and the shift picture's pressure panel and phase marks.
#define _DEFAULT_SOURCE // mkdtemp
#include <dirent.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/fsutil.h"
#include "dctcal/model.h"
#include "dctcal/plot.h"
#include "dctcal/problem.h"
#include "dctcal/shift_plot.h"
#include "dctcal/sim.h"
#include "dctcal/sweep_plot.h"
#include "dctcal/trace.h"

static char tmp[256];

static unsigned mode_of(const char *dir, const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    return stat(path, &st) == 0 ? (unsigned)(st.st_mode & 07777) : 0u;
}

static size_t count(const char *haystack, const char *needle)
{
    size_t n = 0;
    for (const char *s = strstr(haystack, needle); s; s = strstr(s + 1, needle)) {
        ++n;
    }
    return n;
}

/* ---- mode ---- */

/// A new file gets 0666 minus the umask (open(2)); a picture and a data file alike.
static void pictures_should_get_the_mode_of_a_new_file(void)
{
    static const mode_t masks[] = {022, 027, 077};
    for (size_t k = 0; k < sizeof masks / sizeof masks[0]; ++k) {
        mode_t old = umask(masks[k]);
        unsigned expected = 0666u & ~(unsigned)masks[k]; // 0644 under the usual umask 022
        dct_plot *p = dct_plot_create(200, 150);
        dct_plot_cmd(p, "plot x\n");
        char err[512] = "";
        char name[32];
        snprintf(name, sizeof name, "mode_%03o.png", (unsigned)masks[k]);
        CHECK(dct_plot_run(p, tmp, name, err, sizeof err) == DCT_OK);
        dct_plot_destroy(p);
        CHECK(mode_of(tmp, name) == expected);
        char path[512];
        snprintf(path, sizeof path, "%s/mode_%03o.csv", tmp, (unsigned)masks[k]);
        dct_atomic_file f;
        CHECK(dct_atomic_open(&f, path) == DCT_OK);
        fputs("a\n", f.fp);
        CHECK(dct_atomic_commit(&f) == DCT_OK);
        snprintf(name, sizeof name, "mode_%03o.csv", (unsigned)masks[k]);
        CHECK(mode_of(tmp, name) == expected);
        umask(old);
    }
}

/* ---- sweep maps ---- */

static const double rates[3] = {10, 20, 35}, pmax[3] = {4.0, 5.5, 7.0};

/// A 3x3 grid in grid order (rise rate outer). Cost = 1 + index / 10, so the least cost
/// is at index 0; `infeasible` lists indices over a limit, `failed` one failed run.
static dct_search_result *grid_3x3(const int *infeasible, size_t n_infeasible, int failed)
{
    dct_search_result *r = calloc(1, sizeof *r);
    r->trials = calloc(9, sizeof *r->trials);
    r->n_trials = 9;
    for (int k = 0; k < 9; ++k) {
        dct_eval *e = &r->trials[k].eval;
        e->x[0] = rates[k / 3];
        e->x[1] = pmax[k % 3];
        e->shift_time_s = 0.3 + 0.01 * k;
        e->hub_speed_std_rpm = 40 + k;
        e->friction_loss_j = 2000 + 100 * k;
        e->stick_slip_count = (unsigned)(k % 4); // 0..3
        e->cost = 1.0 + 0.1 * k;
        e->feasible = true;
        e->status = DCT_OK;
    }
    for (size_t i = 0; i < n_infeasible; ++i) {
        r->trials[infeasible[i]].eval.feasible = false;
    }
    if (failed >= 0) {
        dct_eval *e = &r->trials[failed].eval;
        e->status = DCT_ERR_SOLVER;
        e->feasible = false;
        e->cost = 1e3; // the failure cost: no value to colour
        e->shift_time_s = NAN;
    }
    return r;
}

static void free_grid(dct_search_result *r)
{
    free(r->trials);
    free(r);
}

static void sweep_maps_should_draw_cells_and_marks(void)
{
    // Index 0 (10 bar/s, 4 bar) and 1 infeasible, 2 failed: the optimum is index 3 (20, 4).
    const int over[] = {0, 1};
    dct_search_result *r = grid_3x3(over, 2, 2);
    dct_plot *p = dct_sweep_metrics_script(r, 3, 3, "three by three");
    CHECK(p != NULL);
    const char *s = dct_plot_commands(p);
    // No interpolation, no surface, no contour: one flat cell per point.
    CHECK(strstr(s, "interpolate") == NULL);
    CHECK(strstr(s, "pm3d") == NULL);
    CHECK(strstr(s, "contour") == NULL);
    CHECK(count(s, "with boxxyerror fs solid 1.0") == 8); // 4 maps: grey base and coloured cells
    // Every grid point, the optimum at (20, 4), the infeasible cells hatched with a key entry.
    CHECK(count(s, "title 'grid point'") == 4);
    CHECK(count(s, "'+' using (20):(4) every ::0::0 with points") == 4);
    CHECK(count(s, "title 'optimum'") == 4);
    CHECK(count(s, "($8 == 0 ? $1 : NaN)") == 8); // a halo and a hatch per map
    CHECK(count(s, "title 'infeasible'") == 4);
    CHECK_STR_CONTAINS(s, "pattern 4");
    // A failed run has no value in any map: each lists the grey cell.
    CHECK(count(s, "title 'no value'") == 4);
    // The count on integer steps: 0..3 in four colours, a tic per integer.
    CHECK_STR_CONTAINS(s, "set cbrange [-0.5:3.5]\nset cbtics 0, 1, 3\n");
    CHECK_STR_CONTAINS(s, "0 '#440154', 1 '#440154'");  // first colour over [-0.5, 0.5)
    CHECK_STR_CONTAINS(s, "3 '#fde725', 4 '#fde725')"); // last over [2.5, 3.5]
    // Tics at the levels themselves (they are not evenly spaced).
    CHECK_STR_CONTAINS(s, "set xtics (10, 20, 35)");
    CHECK_STR_CONTAINS(s, "set ytics (4, 5.5, 7)");
    // The measured value printed in each cell of a coarse grid.
    CHECK(count(s, "with labels boxed") == 4);
    dct_plot_destroy(p);

    p = dct_sweep_cost_script(r, 3, 3, "three by three");
    s = dct_plot_commands(p);
    CHECK(strstr(s, "interpolate") == NULL && strstr(s, "pm3d") == NULL);
    CHECK(count(s, "title 'optimum'") == 1 && count(s, "title 'infeasible'") == 1);
    CHECK(count(s, "title 'no value'") == 1);  // the failed run has no cost
    CHECK_STR_CONTAINS(s, "set autoscale cb"); // a cost is continuous
    dct_plot_destroy(p);

    // The data file: cells half-way between levels, the half-step mirrored at the ends.
    char err[512] = "";
    CHECK(dct_sweep_plots(tmp, r, 3, 3, "three by three", err, sizeof err) == DCT_OK);
    CHECK(mode_of(tmp, "sweep_metrics.png") == 0644 && mode_of(tmp, "sweep_cost.png") == 0644);
    char path[512];
    snprintf(path, sizeof path, "%s/%s", tmp, DCT_SWEEP_GRID_DAT);
    FILE *f = fopen(path, "r");
    char line[512];
    int rows = 0;
    while (f && fgets(line, sizeof line, f)) {
        double x0, x1, lo0, hi0, lo1, hi1;
        char c[5][32];
        int feasible;
        if (line[0] == '#' || line[0] == '\n') continue;
        CHECK(sscanf(line, "%lf %lf %31s %31s %31s %31s %31s %d %lf %lf %lf %lf", &x0, &x1, c[0], c[1], c[2], c[3],
                     c[4], &feasible, &lo0, &hi0, &lo1, &hi1) == 12);
        if (rows == 0) { // 10 bar/s, 4 bar: [5, 15] x [3.25, 4.75]
            CHECK(lo0 == 5 && hi0 == 15 && lo1 == 3.25 && hi1 == 4.75 && feasible == 0);
        }
        if (rows == 2) { // the failed run: no shift time, no cost
            CHECK(strcmp(c[0], "nan") == 0 && strcmp(c[4], "nan") == 0);
        }
        if (rows == 8) { // 35 bar/s, 7 bar: [27.5, 42.5] x [6.25, 7.75]
            CHECK(lo0 == 27.5 && hi0 == 42.5 && lo1 == 6.25 && hi1 == 7.75 && feasible == 1);
        }
        ++rows;
    }
    if (f) fclose(f);
    CHECK(rows == 9);
    free_grid(r);

    // Every point feasible: no hatch, no key entry for it; the title says so.
    r = grid_3x3(NULL, 0, -1);
    p = dct_sweep_metrics_script(r, 3, 3, "all feasible");
    s = dct_plot_commands(p);
    CHECK(strstr(s, "infeasible'") == NULL && strstr(s, "no value") == NULL);
    CHECK(count(s, "'+' using (10):(4) every ::0::0") == 4);
    CHECK_STR_CONTAINS(s, "0 of 9 grid points infeasible");
    dct_plot_destroy(p);
    // Fewer trials than the grid: refused.
    r->n_trials = 8;
    CHECK(dct_sweep_metrics_script(r, 3, 3, "short") == NULL);
    free_grid(r);
}

/* ---- shift picture ---- */

/// Entries of a folder besides . and ..
static int entries_of(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *e; d && (e = readdir(d));) {
        n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    }
    if (d) closedir(d);
    return n;
}

/// M4 thinning (dct_shift_plot_data): every kept pair is a row of the trace, in row order;
/// each series starts and ends with the trace's first and last rows; in every pixel column
/// of the panels it keeps the column's lowest and highest value; at most 4 pairs per pixel
/// column; and the script reads each series where it lies in the file.
static void shift_plot_samples_should_keep_every_pixel_extreme(const dct_trace *trace, const dct_shift_plot_data *d,
                                                               const char *script)
{
    const size_t tcol = (size_t)dct_trace_column(trace, "time_s"), rows = trace->row_count;
    const long width = (long)((0.76 - 0.075) * 1200); // the panels' plot width in pixels
    for (int k = 0; k < d->series_count; ++k) {
        const double *xy = d->xy + 2 * d->first[k];
        size_t n = d->count[k], col = (size_t)d->column[k];
        CHECK(n >= 2 && n <= 4 * (size_t)width && n < rows);
        CHECK(xy[0] == dct_trace_at(trace, 0, tcol) && xy[1] == dct_trace_at(trace, 0, col));
        CHECK(xy[2 * n - 2] == dct_trace_at(trace, rows - 1, tcol) &&
              xy[2 * n - 1] == dct_trace_at(trace, rows - 1, col));
        size_t row = 0;
        bool rows_match = true;
        for (size_t i = 0; i < n && rows_match; ++i, ++row) { // each pair is the next matching row
            while (row < rows &&
                   !(dct_trace_at(trace, row, tcol) == xy[2 * i] && dct_trace_at(trace, row, col) == xy[2 * i + 1])) {
                ++row;
            }
            rows_match = row < rows;
        }
        CHECK(rows_match);
        bool extremes = true;
        double t0 = d->t0, span = d->t1 - d->t0;
        for (size_t i = 0; i < rows; ++i) { // every row's value is within its pixel column's kept range
            double t = dct_trace_at(trace, i, tcol), v = dct_trace_at(trace, i, col);
            long px = (long)((t - t0) / span * (double)width);
            px = px < 0 ? 0 : px >= width ? width - 1 : px;
            double lo = INFINITY, hi = -INFINITY;
            for (size_t j = 0; j < n; ++j) {
                long pj = (long)((xy[2 * j] - t0) / span * (double)width);
                pj = pj < 0 ? 0 : pj >= width ? width - 1 : pj;
                if (pj == px) {
                    lo = fmin(lo, xy[2 * j + 1]);
                    hi = fmax(hi, xy[2 * j + 1]);
                }
            }
            extremes = extremes && v >= lo && v <= hi;
        }
        CHECK(extremes);
        char where[96];
        snprintf(where, sizeof where, "'samples.bin' binary skip=%zu record=%zu ", d->first[k] * 2 * sizeof(double), n);
        CHECK_STR_CONTAINS(script, where);
    }
}

static void shift_plot_should_have_pressures_and_phases(void)
{
    dct_problem_error perr;
    dct_problem *problem = NULL;
    CHECK(dct_problem_load(DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", &problem, &perr) == DCT_OK);
    char msg[256];
    dct_model *model = dct_model_create(problem, msg, sizeof msg);
    CHECK(model != NULL);
    dct_sim_result *r = dct_sim_result_create();
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FAST;
    opt.record_trace = true;
    CHECK(dct_sim_run(model, &opt, r) == DCT_OK);
    dct_shift_plot_data d;
    dct_plot *p = dct_plot_shift_script(model, r->trace, r, "samples.bin", "short run", &d);
    const char *s = dct_plot_commands(p);
    // The pressure panel: command and effective pressure of both clutches.
    const char *cols[] = {"odd_pressure_cmd_bar", "odd_pressure_bar", "even_pressure_cmd_bar", "even_pressure_bar"};
    for (int k = 0; k < 4; ++k) {
        bool drawn = false;
        for (int j = 0; j < d.series_count; ++j) {
            drawn = drawn || d.column[j] == dct_trace_column(r->trace, cols[k]);
        }
        CHECK(drawn);
    }
    CHECK(d.series_count == 10); // 3 speeds, 2 clutch torques and the engine's, 4 pressures
    shift_plot_samples_should_keep_every_pixel_extreme(r->trace, &d, s);
    dct_shift_plot_data_free(&d);
    CHECK_STR_CONTAINS(s, "set ylabel 'clutch pressure (bar)'");
    CHECK_STR_CONTAINS(s, "set ylabel 'speed (rpm)'");
    CHECK_STR_CONTAINS(s, "set ylabel 'clutch torque (N m)'");
    CHECK_STR_CONTAINS(s, "set xlabel 'time (s)'");
    // A line at each phase boundary the run had, through every panel (arrows persist
    // across the multiplot's three plots); the command and fill end always.
    char at[96];
    snprintf(at, sizeof at, "from first %.9g, graph 0", r->t_command_s);
    CHECK_STR_CONTAINS(s, at);
    snprintf(at, sizeof at, "from first %.9g, graph 0", r->t_fill_end_s);
    CHECK_STR_CONTAINS(s, at);
    CHECK(isfinite(r->t_sync_s) && isfinite(r->t_sync_confirmed_s));
    snprintf(at, sizeof at, "from first %.9g, graph 0", r->t_sync_confirmed_s);
    CHECK_STR_CONTAINS(s, at);
    CHECK(count(s, "\nplot ") == 3);
    CHECK(strstr(s, "unset arrow") == NULL);
    CHECK_STR_CONTAINS(s, "shift command");
    CHECK_STR_CONTAINS(s, "end of sync dwell");
    dct_plot_destroy(p);
    dct_shift_plot_data_free(&d);
    // A NaN at the start of a pixel column (gnuplot skips it) must not hide the column's
    // extremes: the drum speed NaN in row 0 and a spike in row 2, the same pixel column.
    dct_trace *odd = dct_trace_create(r->trace->column_count, (const char *const *)r->trace->names, 16);
    const int drum = dct_trace_column(r->trace, "drum_speed_rpm");
    CHECK(odd != NULL && drum >= 0);
    bool copied = true;
    for (size_t i = 0; odd && drum >= 0 && i < r->trace->row_count; ++i) {
        double row[512];
        for (size_t c = 0; c < r->trace->column_count && c < 512; ++c) row[c] = dct_trace_at(r->trace, i, c);
        row[drum] = i == 0 ? NAN : i == 2 ? 1.0e5 : row[drum];
        copied = copied && dct_trace_append(odd, row) == DCT_OK;
    }
    CHECK(copied);
    p = dct_plot_shift_script(model, odd, r, "samples.bin", "NaN first", &d);
    double drum_max = -INFINITY;
    for (int k = 0; k < d.series_count; ++k) {
        for (size_t j = 0; d.column[k] == drum && j < d.count[k]; ++j) {
            drum_max = fmax(drum_max, d.xy[2 * (d.first[k] + j) + 1]);
        }
    }
    CHECK(drum_max == 1.0e5);
    dct_plot_destroy(p);
    dct_shift_plot_data_free(&d);
    dct_trace_destroy(odd);
    // Without a run record: the panels, no marks.
    p = dct_plot_shift_script(model, r->trace, NULL, "samples.bin", "no record", &d);
    CHECK(strstr(dct_plot_commands(p), "set arrow") == NULL);
    CHECK(count(dct_plot_commands(p), "\nplot ") == 3);
    dct_plot_destroy(p);
    dct_shift_plot_data_free(&d);
    // The whole picture: shift.png appears and the samples' temporary file is gone.
    char dir[300], err[512] = "";
    snprintf(dir, sizeof dir, "%s/shift", tmp);
    CHECK(mkdir(dir, 0755) == 0);
    CHECK(dct_plot_shift(model, r->trace, r, dir, "shift.png", "short run", err, sizeof err) == DCT_OK);
    CHECK(mode_of(dir, "shift.png") == 0644u);
    CHECK(entries_of(dir) == 1);
    dct_sim_result_destroy(r);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

int main(void)
{
    umask(022); // the usual umask: every output 0644
    snprintf(tmp, sizeof tmp, "/tmp/dctcal_test_plots.XXXXXX");
    if (!mkdtemp(tmp)) {
        perror("mkdtemp");
        return 2;
    }
    pictures_should_get_the_mode_of_a_new_file();
    sweep_maps_should_draw_cells_and_marks();
    shift_plot_should_have_pressures_and_phases();
    printf("pictures in %s\n", tmp);
    if (check_failures == 0 && !getenv("DCTCAL_KEEP_TEST_FILES")) {
        dct_remove_tree(tmp);
    }
    return check_report("test_plots");
}
