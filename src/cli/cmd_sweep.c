// SPDX-License-Identifier: MIT
/// dctcal sweep: a dense grid at one life point, sweep.csv and heat maps.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/sweep_plot.h"

#include "cli/search_cli.h"

const cli_option cli_sweep_options[] = {{"stage", true},    {"life-km", true}, {"grid", true},          {"set", true},
                                        {"fidelity", true}, {"out", true},     {"quiet", false},        {"store", true},
                                        {"resume", false},  {"threads", true}, {"shift-control", true}, {NULL, false}};

const char cli_sweep_help[] =
    "usage: dctcal sweep PROBLEM.yaml [--stage S | --life-km KM] [--grid NxM|levels] [--out DIR]\n"
    "\n"
    "Simulates every point of a grid over rise rate x max pressure and writes\n"
    "DIR/sweep.csv (x, the four metrics, cost, feasibility per point) and maps of\n"
    "each metric and the cost (DIR/sweep_metrics.png, DIR/sweep_cost.png), like the\n"
    "paper's Fig. 20-22: one flat cell per grid point (no interpolation), the grid\n"
    "points, the optimum and the infeasible points marked. --grid levels runs the\n"
    "paper's 3x3 levels.\n"
    "\n"
    "options:\n"
    "  --stage S          life stage (default: the first)\n"
    "  --life-km KM       a life position instead\n"
    "  --grid NxM|levels  N, M in 2..201 (default: problem dense_grid); --set grid_n, grid_m,\n"
    "                     levels_x0, levels_x1 override it, and the maps show the grid in force\n"
    "  --set NAME=VALUE   a search parameter (docs/search.md section 5), repeatable\n"
    "  --fidelity F       fast|full (default: problem)\n"
    "  --shift-control M  paper|coordinated (default: problem shift.control)\n"
    "  --out DIR          output folder (default out/sweep)\n"
    "  --resume           reuse the evaluations in the store\n"
    "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
    "  --threads N        simulations at once, 1..64 (default: the machine's cores)\n"
    "  --quiet            print nothing on success\n";

/// The grid the search will run (the problem's or --grid's, then --set grid_n, grid_m,
/// levels_x0, levels_x1): what the maps and the summary show. At most 201 x 201, as --grid.
static int grid_in_force(const search_setup *s, unsigned *n, unsigned *m)
{
    dct_search_def def;
    dct_search_problem sp = dct_search_problem_default();
    dct_calib_search_bounds(s->problem, sp.lower, sp.upper);
    sp.objective = dct_calib_evaluate;
    char msg[512] = "";
    // Checked for the grid method the sweep runs (the load checked the problem's method).
    if (!search_setup_def(s, s->method, &def) || dct_search_def_validate(&def, &sp, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal sweep: --method %s: %s\n", s->method,
                  msg[0] ? cli_path_shown(msg) : "a --set does not apply");
        return DCT_EXIT_USAGE;
    }
    bool levels = strcmp(s->method, "grid:levels") == 0;
    *n = levels ? (def.levels_x0.count ? def.levels_x0.count : 3) : def.grid_n;
    *m = levels ? (def.levels_x1.count ? def.levels_x1.count : 3) : def.grid_m;
    if (*n < 2 || *m < 2 || *n > 201 || *m > 201) {
        cli_error("dctcal sweep: the grid in force is %ux%u: expected 2 <= N, M <= 201 (a sweep draws each point; "
                  "see --set grid_n, grid_m, levels_x0, levels_x1)\n",
                  *n, *m);
        return DCT_EXIT_USAGE;
    }
    return DCT_EXIT_OK;
}

/// --grid NxM: two whole numbers in 2..201 (strict integer grammar) around one 'x'.
static bool parse_grid(const char *grid, unsigned *n, unsigned *m)
{
    const char *x = strpbrk(grid, "xX");
    long long a = 0, b = 0;
    if (!x || !cli_text_is_long(grid, (size_t)(x - grid), 2, 201, &a) ||
        !cli_text_is_long(x + 1, strlen(x + 1), 2, 201, &b)) {
        return false;
    }
    *n = (unsigned)a;
    *m = (unsigned)b;
    return true;
}

int cmd_sweep(const cli_args *a)
{
    dct_status commit_st = DCT_OK;
    const char *out = cli_get(a, "out") ? cli_get(a, "out") : "out/sweep";
    search_setup s;
    int rc = search_setup_load(a, out, &s);
    dct_calib_task task;
    memset(&task, 0, sizeof task);
    unsigned n = 0, m = 0;
    const char *grid = cli_get(a, "grid");
    if (rc == DCT_EXIT_OK) {
        n = s.problem->calibration.dense_grid[0];
        m = s.problem->calibration.dense_grid[1];
        s.method = "grid";
        if (grid && strcmp(grid, "levels") == 0) {
            s.method = "grid:levels";
            n = s.problem->shift->rise_rate_bar_per_s.level_count;
            m = s.problem->shift->max_pressure_bar.level_count;
        } else if (grid) {
            if (!parse_grid(grid, &n, &m)) {
                cli_error("dctcal sweep: --grid '%s': expected NxM with 2 <= N, M <= 201, or 'levels'\n",
                          cli_shown(grid));
                rc = DCT_EXIT_USAGE;
            } else {
                s.problem->calibration.dense_grid[0] = n;
                s.problem->calibration.dense_grid[1] = m;
            }
        }
    }
    if (rc == DCT_EXIT_OK) rc = grid_in_force(&s, &n, &m);
    if (rc == DCT_EXIT_OK) rc = search_single_point(a, &s, &task.point);
    if (rc == DCT_EXIT_OK) rc = search_setup_open_store(a, out, &s); // after every check: see search_setup_load
    char err[512];
    dct_outputs outs;
    memset(&outs, 0, sizeof outs);
    if (rc == DCT_EXIT_OK) rc = search_stage_and_run("sweep", out, &s, &outs, &task, 1, false);
    if (rc == DCT_EXIT_OK && task.search.n_trials < (size_t)n * m) {
        // A wall-time limit or a --set budget ended the grid early: no map of half a grid.
        const dct_search_result *r = &task.search;
        bool wall = r->stop_reason == DCT_SEARCH_STOP_WALL_TIME, budget = r->stop_reason == DCT_SEARCH_STOP_BUDGET;
        cli_error("dctcal sweep: the sweep stopped after %zu of the %ux%u grid's %u points (%s): nothing written; "
                  "the finished points are in the store: %s and run again with --resume\n",
                  r->n_trials, n, m, n * m, dct_search_stop_reason_name(r->stop_reason),
                  wall     ? "raise the wall-time limit (calibration.time_limit_s, or --set max_wall_s=S)"
                  : budget ? "raise --set max_evals (or drop it: the budget fits the grid by default)"
                           : "remove the cause");
        rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK) {
        char path[4096], title[256];
        if (write_trials_csv(dct_outputs_path(&outs, "sweep.csv", path, sizeof path), &task.search) != DCT_OK) {
            cli_error("dctcal sweep: cannot write %s/sweep.csv\n", cli_path_shown(out));
            rc = DCT_EXIT_FAILURE;
        } else {
            snprintf(title, sizeof title, "%s, %s, %ux%u grid, %s fidelity", s.problem->name, task.point.label, n, m,
                     fidelity_label(s.fidelity));
            if (dct_sweep_plots(outs.stage, &task.search, n, m, title, err, sizeof err) != DCT_OK ||
                (commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
                cli_error("dctcal sweep: %s: %s\n", cli_path_shown(out), err);
                rc = cli_commit_exit(commit_st);
            } else if (!s.quiet) {
                const dct_search_result *r = &task.search;
                cli_say("%ux%u sweep of %s: best rise rate %.3f bar/s, max pressure %.3f bar, cost %.4f (%s), %zu "
                        "evaluations\n",
                        n, m, task.point.label, r->best.x[0], r->best.x[1], r->best.cost,
                        r->feasible ? "feasible" : "INFEASIBLE", r->n_evals);
            }
        }
    }
    dct_outputs_abort(&outs);
    dct_calib_tasks_clear(&task, 1);
    search_setup_free(&s);
    return rc;
}
