// SPDX-License-Identifier: MIT
/// dctcal compare: every method against the dense grid, per stage.
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/plot.h"

#include "cli/search_cli.h"

static const char *const compare_methods[] = {"grid", "grid:levels", "nlopt", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA",
                                              "ipopt"};
enum {
    COMPARE_METHODS = sizeof compare_methods / sizeof compare_methods[0]
};

const cli_option cli_compare_options[] = {
    {"out", true},   {"set", true},     {"fidelity", true}, {"threads", true},       {"quiet", false},
    {"store", true}, {"resume", false}, {"stages", true},   {"shift-control", true}, {NULL, false}};

const char cli_compare_help[] =
    "usage: dctcal compare PROBLEM.yaml [--out DIR] [--stages early,final] [--fidelity F]\n"
    "\n"
    "Runs every method on every life stage: the dense grid (problem dense_grid, the\n"
    "reference optimum), the paper's 3x3 levels, nlopt (DIRECT-L + COBYLA), nlopt:GN_CRS2_LM,\n"
    "nlopt:LN_BOBYQA and ipopt. Writes DIR/compare.md and DIR/compare.csv (per stage and\n"
    "method: best x, cost, evaluations, wall time, gap to the dense-grid optimum, evaluations\n"
    "until within 1 % of it) and DIR/surface_<stage>.png (the cost surface with every\n"
    "method's evaluated points).\n"
    "\n"
    "options:\n"
    "  --stages LIST      comma-separated life stages (default all)\n"
    "  --set NAME=VALUE   a search parameter for every method, repeatable (e.g. fd_step=0.01)\n"
    "  --fidelity F       fast|full (default: problem)\n"
    "  --shift-control M  paper|coordinated (default: problem shift.control)\n"
    "  --out DIR          output folder (default results/compare)\n"
    "  --resume           reuse the evaluations in the store\n"
    "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
    "  --threads N        simulations at once, 1..64 (default: the machine's cores)\n"
    "  --quiet            print nothing on success\n";

/// Real evaluations until the best feasible cost so far is within 1 % of `target`; 0 if never.
/// Evaluations until the best feasible cost is within 1 % of target (0: never). A point counts
/// the first time the search asks for it, evaluated now or read from the store on --resume (as
/// the budget counts it), so a resumed comparison reports what the first run did.
static size_t evals_to_target(const dct_search_result *r, double target)
{
    size_t evals = 0;
    double best = INFINITY;
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        bool first = true; // an x asked before is the run's own cache hit
        for (size_t j = 0; first && j < i; ++j)
            if (memcmp(r->trials[j].eval.x, t->eval.x, sizeof t->eval.x) == 0) first = false;
        if (first) ++evals;
        if (t->eval.feasible && t->eval.cost < best) best = t->eval.cost;
        if (best <= target + 0.01 * fabs(target)) return evals;
    }
    return 0;
}

/// Renames a staged file (written under a fixed name for gnuplot) to its stage's name.
static dct_status rename_staged(const char *dir, const char *from, const char *to, char *err, size_t err_size)
{
    char a[DCT_PATH_MAX], b[DCT_PATH_MAX];
    if (!dct_path_fits(dct_path_join(a, sizeof a, dir, from)) || !dct_path_fits(dct_path_join(b, sizeof b, dir, to))) {
        snprintf(err, err_size, "cannot rename %s to %s: the path is longer than %d characters", from, to,
                 DCT_PATH_MAX - 1);
        return DCT_ERR_IO;
    }
    if (rename(a, b) != 0) {
        snprintf(err, err_size, "cannot rename %s to %s (%s)", from, to, strerror(errno));
        return DCT_ERR_IO;
    }
    return DCT_OK;
}

/// Colour-box tics of the log cost scale: five, evenly spaced in log between the least
/// and the largest cost of the grid (the range rarely spans a decade, whose tics gnuplot
/// would draw alone).
static void surface_cb_tics(dct_plot *p, const dct_search_result *g)
{
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < g->n_trials; ++i) {
        double c = g->trials[i].eval.cost;
        if (isfinite(c) && c > 0) {
            lo = fmin(lo, c);
            hi = fmax(hi, c);
        }
    }
    if (!(hi > lo)) return;
    dct_plot_cmd(p, "set cbrange [%.9g:%.9g]\nset cbtics (", lo, hi);
    for (int k = 0; k <= 4; ++k) {
        double t = lo * pow(hi / lo, k / 4.0);
        dct_plot_cmd(p, "%s'%.3g' %.9g", k ? ", " : "", t, t);
    }
    dct_plot_cmd(p, ")\n");
}

/// surface_<stage>.dat, surface_<stage>_points.dat and surface_<stage>.png in the staging
/// folder `dir`. gnuplot sees the data only under fixed names; the stage names the files
/// afterwards.
static dct_status write_surface(const char *dir, const char *stage, const dct_calib_task *tasks, unsigned n, unsigned m,
                                const char *title, char *err, size_t err_size)
{
    char dat[4096], pts[4096];
    dct_atomic_file f;
    if (dct_atomic_open(&f, dct_path_join(dat, sizeof dat, dir, "surface.dat")) != DCT_OK) return DCT_ERR_IO;
    const dct_search_result *g = &tasks[0].search; // the dense grid, in grid order
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < m; ++j) {
            size_t k = (size_t)i * m + j;
            if (k < g->n_trials)
                fprintf(f.fp, "%.6g %.6g %.6g %d\n", g->trials[k].eval.x[0], g->trials[k].eval.x[1],
                        g->trials[k].eval.cost, g->trials[k].eval.feasible ? 1 : 0);
        }
        fprintf(f.fp, "\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    if (dct_atomic_open(&f, dct_path_join(pts, sizeof pts, dir, "surface_points.dat")) != DCT_OK) return DCT_ERR_IO;
    for (int k = 1; k < (int)COMPARE_METHODS; ++k) {
        fprintf(f.fp, "# %s\n", compare_methods[k]);
        for (size_t i = 0; i < tasks[k].search.n_trials; ++i) {
            const dct_eval *e = &tasks[k].search.trials[i].eval;
            fprintf(f.fp, "%.6g %.6g 0\n", e->x[0], e->x[1]);
        }
        fprintf(f.fp, "\n\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    dct_plot *p = dct_plot_create(1000, 750);
    if (!p) return DCT_ERR_NOMEM;
    dct_plot_cmd(p,
                 "set title %s . \"%s\"\nset xlabel 'rise rate (bar/s)'\nset ylabel 'max pressure (bar)'\n"
                 "set key below horizontal\nset logscale cb\nset cblabel 'cost (log scale)'\nset autoscale xfix\n"
                 "set autoscale yfix\nset tics out\nset bmargin 6\n"
                 "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n",
                 dct_plot_label(p, title), g->feasible ? "" : "\\nno feasible grid point: every point is over a limit");
    surface_cb_tics(p, g);
    dct_plot_cmd(
        p,
        // One flat pixel per point of the (evenly spaced) dense grid: no interpolation. A
        // grid cut short (max_evals) makes no image: its points are drawn as squares.
        "plot 'surface.dat' using 1:2:3 with %s notitle, "
        "'' using ($4 == 0 ? $1 : NaN):2 with points pt 3 ps 0.8 lc rgb '#9e9e9e' title 'infeasible grid point', "
        "'surface_points.dat' index 0 using 1:2 with points pt 5 ps 1.4 lc rgb '#e7298a' title 'paper 3x3', "
        "'' index 1 using 1:2 with points pt 7 ps 0.8 lc rgb 'black' title 'nlopt', "
        "'' index 2 using 1:2 with points pt 1 ps 1.0 lc rgb '#00aa00' title 'nlopt:GN_CRS2_LM', "
        "'' index 3 using 1:2 with points pt 2 ps 1.0 lc rgb 'red' title 'nlopt:LN_BOBYQA', "
        "'' index 4 using 1:2 with points pt 6 ps 1.0 lc rgb 'cyan' title 'ipopt'",
        g->n_trials >= (size_t)n * m ? "image" : "points pt 5 ps 2.5 lc palette");
    if (g->feasible && g->found) {
        dct_plot_cmd(p,
                     ", '+' using (%.9g):(%.9g) every ::0::0 with points pt 6 ps 3 lw 3 lc rgb '#e41a1c' "
                     "title 'dense-grid optimum'",
                     g->best.x[0], g->best.x[1]);
    }
    dct_plot_cmd(p, "\n");
    dct_status st = dct_plot_run(p, dir, "surface.png", err, err_size);
    dct_plot_destroy(p);
    const char *suffixes[3][2] = {
        {"surface.dat", ".dat"}, {"surface_points.dat", "_points.dat"}, {"surface.png", ".png"}};
    char safe[128];
    snprintf(safe, sizeof safe, "%s", stage);
    for (char *c = safe; *c; ++c) {
        if (*c == '/' || (unsigned char)*c < 0x20) *c = '_'; // a file name, not a path
    }
    for (int i = 0; i < 3 && st == DCT_OK; ++i) {
        char name[256];
        snprintf(name, sizeof name, "surface_%s%s", safe, suffixes[i][1]);
        st = rename_staged(dir, suffixes[i][0], name, err, err_size);
    }
    return st;
}

/// True when `name` is one of the comma-separated items of `list`.
static bool listed(const char *list, const char *name)
{
    size_t len = strlen(name);
    for (const char *item = list; item; item = strchr(item, ',') ? strchr(item, ',') + 1 : NULL) {
        if (strncmp(item, name, len) == 0 && (item[len] == ',' || item[len] == '\0')) return true;
    }
    return false;
}

/// The stages to compare (--stages LIST, default all) in problem order, malloc'ed. Every
/// item of LIST must name a stage: a typo is a usage error, never a silently shorter run.
static int select_stages(const cli_args *a, const search_setup *s, dct_calib_point **out, size_t *count)
{
    const char *only = cli_get(a, "stages");
    *out = calloc(s->point_count ? s->point_count : 1, sizeof **out);
    *count = 0;
    if (!*out) {
        cli_error("dctcal compare: out of memory\n");
        return DCT_EXIT_FAILURE;
    }
    for (const char *item = only; item; item = strchr(item, ',') ? strchr(item, ',') + 1 : NULL) {
        size_t len = strcspn(item, ",");
        bool known = false;
        for (size_t k = 0; k < s->point_count && !known; ++k) {
            known = s->points[k].stage[0] && strlen(s->points[k].stage) == len &&
                    strncmp(s->points[k].stage, item, len) == 0;
        }
        if (!known) {
            char wrong[256];
            snprintf(wrong, sizeof wrong, "%.*s", (int)(len < 200 ? len : 200), item);
            char names[512];
            cli_stage_names(s->problem, names, sizeof names);
            cli_error("dctcal compare: --stages '%s': '%s' is no life stage of %s: expected some of %s\n",
                      cli_shown(only), cli_shown(wrong), cli_shown(a->positional[0]), names);
            return DCT_EXIT_USAGE;
        }
    }
    for (size_t k = 0; k < s->point_count; ++k) {
        if (s->points[k].stage[0] && (!only || listed(only, s->points[k].stage))) (*out)[(*count)++] = s->points[k];
    }
    if (*count == 0) {
        cli_error("dctcal compare: --stages '%s': no such life stage\n", cli_shown(only));
        return DCT_EXIT_USAGE;
    }
    return DCT_EXIT_OK;
}

int cmd_compare(const cli_args *a)
{
    dct_status commit_st = DCT_OK;
    const char *out = cli_get(a, "out") ? cli_get(a, "out") : "results/compare";
    search_setup s;
    int rc = search_setup_load(a, out, &s);
    dct_calib_point *stages = NULL;
    size_t ns = 0;
    if (rc == DCT_EXIT_OK) rc = select_stages(a, &s, &stages, &ns);
    if (rc == DCT_EXIT_OK) rc = search_setup_open_store(a, out, &s); // after every check: see search_setup_load
    if (rc != DCT_EXIT_OK) {
        free(stages);
        search_setup_free(&s);
        return rc;
    }
    size_t nt = ns * COMPARE_METHODS;
    dct_calib_task *tasks = calloc(nt, sizeof *tasks);
    if (!tasks) {
        free(stages);
        search_setup_free(&s);
        return DCT_EXIT_FAILURE;
    }
    for (size_t i = 0; i < ns; ++i) {
        for (size_t k = 0; k < COMPARE_METHODS; ++k) {
            tasks[i * COMPARE_METHODS + k].point = stages[i];
            tasks[i * COMPARE_METHODS + k].method = compare_methods[k];
        }
    }
    char err[512];
    dct_outputs outs;
    rc = search_stage_and_run("compare", out, &s, &outs, tasks, nt, false);
    if (rc == DCT_EXIT_OK) {
        char md_path[4096], csv_path[4096], title[256];
        dct_atomic_file md, csv;
        memset(&md, 0, sizeof md);
        memset(&csv, 0, sizeof csv);
        bool ok = dct_atomic_open(&md, dct_outputs_path(&outs, "compare.md", md_path, sizeof md_path)) == DCT_OK;
        ok = ok && dct_atomic_open(&csv, dct_outputs_path(&outs, "compare.csv", csv_path, sizeof csv_path)) == DCT_OK;
        if (ok) {
            // The command line as given: every --set, however many (no fixed buffer).
            size_t sets_size = 1;
            for (size_t i = 0; i < s.setting_count; ++i) sets_size += strlen(s.settings[i]) + 7;
            char *sets = calloc(sets_size, 1);
            for (size_t i = 0, used = 0; sets && i < s.setting_count; ++i) {
                used += (size_t)snprintf(sets + used, sets_size - used, " --set %s", s.settings[i]);
            }
            // The command as run: every option that shapes the result (threads are below).
            const char *only = cli_get(a, "stages");
            unsigned budget = s.problem->calibration.max_evaluations; // or --set max_evals
            dct_search_def bd;
            if (search_setup_def(&s, "nlopt", &bd)) budget = bd.stop.max_evals;
            fprintf(md.fp,
                    "# Method comparison: %s\n\nMade by `dctcal compare %s --fidelity %s%s%s%s --out %s` (budget %u "
                    "evaluations "
                    "per search, seed %lu, %u threads). Gap = (best cost - dense-grid best) / dense-grid best. "
                    "\"To 1 %%\" = evaluations until the best feasible cost was within 1 %% of the dense-grid "
                    "optimum (- = never); a point read from the store on --resume counts as evaluated, the wall "
                    "time is this run's.\n",
                    s.problem->name, a->positional[0], fidelity_label(s.fidelity), only ? " --stages " : "",
                    only ? only : "", sets ? sets : " (--set options: out of memory)", out, budget,
                    s.problem->calibration.seed, s.threads);
            free(sets);
            fprintf(csv.fp, "stage,method,rise_rate_bar_per_s,max_pressure_bar,cost,feasible,evaluations,cache_hits,"
                            "failed,wall_time_s,gap_to_dense_grid,evaluations_to_1pct,method_status\n");
            for (size_t i = 0; i < ns; ++i) {
                const dct_calib_task *ts = &tasks[i * COMPARE_METHODS];
                double ref = ts[0].search.best.cost;
                fprintf(md.fp,
                        "\n## Stage %s\n\n| method | rise rate (bar/s) | max pressure (bar) | best cost | feasible | "
                        "evaluations | wall time (s) | gap to dense grid | to 1 %% "
                        "|\n|---|---|---|---|---|---|---|---|---|\n",
                        stages[i].stage);
                for (size_t k = 0; k < COMPARE_METHODS; ++k) {
                    const dct_search_result *r = &ts[k].search;
                    double gap = (r->best.cost - ref) / fabs(ref);
                    size_t to1 = evals_to_target(r, ref);
                    char to1s[32];
                    if (to1)
                        snprintf(to1s, sizeof to1s, "%zu", to1);
                    else
                        snprintf(to1s, sizeof to1s, "-");
                    fprintf(md.fp, "| %s | %.3f | %.3f | %.5f | %s | %zu | %.2f | %+.2f %% | %s |\n",
                            compare_methods[k], r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? "yes" : "no",
                            r->n_evals + r->n_resumed, r->wall_s, 100.0 * gap, to1s);
                    char status[DCT_SEARCH_TEXT_MAX];
                    snprintf(status, sizeof status, "%s", r->method_status);
                    for (char *c = status; *c; ++c)
                        if (*c == ',' || *c == '"') *c = ';';
                    // "never" is an empty field: 0 would read as "within 1 % at once".
                    fprintf(csv.fp, "%s,%s,%.10g,%.10g,%.10g,%d,%zu,%zu,%zu,%.6g,%.6g,%s,%s\n", stages[i].stage,
                            compare_methods[k], r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? 1 : 0,
                            r->n_evals + r->n_resumed, r->n_cache_hits - r->n_resumed, r->n_failed, r->wall_s, gap,
                            to1 ? to1s : "", status);
                }
                // The grid the dense-grid method ran: the problem's, or --set grid_n / grid_m.
                unsigned gn = s.problem->calibration.dense_grid[0], gm = s.problem->calibration.dense_grid[1];
                dct_search_def gd;
                if (search_setup_def(&s, "grid", &gd)) {
                    gn = gd.grid_n;
                    gm = gd.grid_m;
                }
                snprintf(title, sizeof title, "%s, stage %s: cost surface (%ux%u grid) and evaluated points",
                         s.problem->name, stages[i].stage, gn, gm);
                if (rc == DCT_EXIT_OK &&
                    write_surface(outs.stage, stages[i].stage, ts, gn, gm, title, err, sizeof err) != DCT_OK) {
                    cli_error("dctcal compare: %s\n", err);
                    rc = DCT_EXIT_FAILURE;
                }
            }
            if (dct_atomic_commit(&md) != DCT_OK || dct_atomic_commit(&csv) != DCT_OK) ok = false;
        }
        dct_atomic_abort(&md);
        dct_atomic_abort(&csv);
        if (!ok) {
            cli_error("dctcal compare: cannot write the comparison in %s\n", cli_path_shown(out));
            rc = DCT_EXIT_FAILURE;
        } else if (rc == DCT_EXIT_OK && (commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
            cli_error("dctcal compare: %s\n", err);
            rc = cli_commit_exit(commit_st);
        } else if (rc == DCT_EXIT_OK && !s.quiet) {
            cli_say("wrote %s/compare.md and %s/compare.csv\n", cli_path_shown(out), cli_path_shown(out));
        }
    }
    dct_outputs_abort(&outs);
    dct_calib_tasks_clear(tasks, nt);
    free(tasks);
    free(stages);
    search_setup_free(&s);
    return rc;
}
