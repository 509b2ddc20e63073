// SPDX-License-Identifier: MIT
/// dctcal compare: every method against the dense grid, per stage.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/fsutil.h"
#include "dctcal/plot.h"

#include "search_cli.h"

static const char *const compare_methods[] = {"grid", "grid:levels", "nlopt", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA",
                                              "ipopt"};
enum { COMPARE_METHODS = sizeof compare_methods / sizeof compare_methods[0] };

static const char *const compare_known[] = {"out", "set", "fidelity", "threads", "quiet", "store", "resume", "stages", "help", NULL};
static const char *const compare_flags[] = {"quiet", "resume", "help", NULL};

static void compare_usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal compare PROBLEM.yaml [--out DIR] [--stages early,final] [--fidelity F]\n"
            "\n"
            "Runs every method on every life stage: the dense grid (problem dense_grid, the\n"
            "reference optimum), the paper's 3x3 levels, nlopt (DIRECT-L + COBYLA), nlopt:GN_CRS2_LM,\n"
            "nlopt:LN_BOBYQA and ipopt. Writes DIR/compare.md and DIR/compare.csv (per stage and\n"
            "method: best x, cost, evaluations, wall time, gap to the dense-grid optimum, evaluations\n"
            "until within 1 %% of it) and DIR/surface_<stage>.png (the cost surface with every\n"
            "method's evaluated points).\n"
            "\n"
            "options: --stages LIST (default all), --fidelity fast|full, --threads N, --quiet,\n"
            "         --set NAME=VALUE (a search parameter for every method, repeatable; e.g. fd_step=0.01)\n");
}

/// Real evaluations until the best feasible cost so far is within 1 % of `target`; 0 if never.
static size_t evals_to_target(const dct_search_result *r, double target)
{
    size_t evals = 0;
    double best = INFINITY;
    for (size_t i = 0; i < r->n_trials; ++i) {
        const dct_search_trial *t = &r->trials[i];
        if (!t->cache_hit) ++evals;
        if (t->eval.feasible && t->eval.cost < best) best = t->eval.cost;
        if (best <= target + 0.01 * fabs(target)) return evals;
    }
    return 0;
}

static dct_status write_surface(const char *out, const char *stage, const dct_calib_task *tasks, unsigned n, unsigned m,
                                const char *title, char *err, size_t err_size)
{
    char dat[4096], pts[4096], png[4096], name[128];
    snprintf(name, sizeof name, "surface_%s.dat", stage);
    dct_path_join(dat, sizeof dat, out, name);
    dct_atomic_file f;
    if (dct_atomic_open(&f, dat) != DCT_OK) return DCT_ERR_IO;
    const dct_search_result *g = &tasks[0].search; // the dense grid, in grid order
    for (unsigned i = 0; i < n; ++i) {
        for (unsigned j = 0; j < m; ++j) {
            size_t k = (size_t)i * m + j;
            if (k < g->n_trials) fprintf(f.fp, "%.6g %.6g %.6g\n", g->trials[k].eval.x[0], g->trials[k].eval.x[1], g->trials[k].eval.cost);
        }
        fprintf(f.fp, "\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    snprintf(name, sizeof name, "surface_%s_points.dat", stage);
    dct_path_join(pts, sizeof pts, out, name);
    if (dct_atomic_open(&f, pts) != DCT_OK) return DCT_ERR_IO;
    for (int k = 1; k < (int)COMPARE_METHODS; ++k) {
        fprintf(f.fp, "# %s\n", compare_methods[k]);
        for (size_t i = 0; i < tasks[k].search.n_trials; ++i) {
            const dct_eval *e = &tasks[k].search.trials[i].eval;
            fprintf(f.fp, "%.6g %.6g 0\n", e->x[0], e->x[1]);
        }
        fprintf(f.fp, "\n\n");
    }
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    char script[20000];
    snprintf(script, sizeof script,
             "set terminal pngcairo noenhanced size 1000,750 font 'sans,10'\nset output '@OUT@'\n"
             "set title '%s'\nset xlabel 'rise rate (bar/s)'\nset ylabel 'max pressure (bar)'\n"
             "set view map\nset key below horizontal\nset logscale cb\nset cblabel 'cost (log scale)'\nset pm3d map interpolate 0,0\n"
             "splot '%s' using 1:2:3 with pm3d notitle, "
             "'%s' index 0 using 1:2:3 with points pt 5 ps 1.6 lc rgb 'white' title 'paper 3x3', "
             "'' index 1 using 1:2:3 with points pt 7 ps 0.8 lc rgb 'black' title 'nlopt', "
             "'' index 2 using 1:2:3 with points pt 1 ps 1.0 lc rgb '#00aa00' title 'nlopt:GN_CRS2_LM', "
             "'' index 3 using 1:2:3 with points pt 2 ps 1.0 lc rgb 'red' title 'nlopt:LN_BOBYQA', "
             "'' index 4 using 1:2:3 with points pt 6 ps 1.0 lc rgb 'cyan' title 'ipopt'\n",
             title, dat, pts);
    snprintf(name, sizeof name, "surface_%s.png", stage);
    return dct_plot_run_script(script, dct_path_join(png, sizeof png, out, name), err, err_size);
}

/// The first name of the comma-separated list that is no life stage of pts, or NULL.
static const char *first_unknown_stage(const char *list, const dct_calib_point *pts, size_t n)
{
    for (const char *name = list;; ++name) {
        size_t len = strcspn(name, ",");
        bool known = false;
        for (size_t k = 0; k < n && !known; ++k) {
            known = pts[k].stage[0] && strlen(pts[k].stage) == len && strncmp(pts[k].stage, name, len) == 0;
        }
        if (!known) return name;
        name += len;
        if (*name == '\0') return NULL;
    }
}

/// Every name of --stages must be a life stage of the problem (exit 2), checked before the
/// output folder and the store are made.
static int check_stages_option(const cli_args *a)
{
    const char *only = cli_get(a, "stages");
    if (!only) return DCT_EXIT_OK;
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    const char *unknown = NULL;
    if (problem->shift) {
        dct_calib_point pts[96];
        unknown = first_unknown_stage(only, pts, dct_calib_points(problem, pts, 96));
    }
    if (unknown) {
        fprintf(stderr, "dctcal compare: --stages '%s': no such life stage '%.*s' in %s\n", only,
                (int)strcspn(unknown, ","), unknown, a->positional[0]);
        rc = DCT_EXIT_USAGE;
    }
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}

int cmd_compare(int argc, char **argv)
{
    cli_args a;
    if (!cli_parse(argc, argv, compare_flags, &a)) return DCT_EXIT_USAGE;
    if (cli_flag(&a, "help")) {
        compare_usage(stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(&a, compare_known)) return DCT_EXIT_USAGE;
    if (a.positional_count != 1) {
        compare_usage(stderr);
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(&a, "out") ? cli_get(&a, "out") : "results/compare";
    int rc = check_stages_option(&a);
    if (rc != DCT_EXIT_OK) return rc;
    search_setup s;
    rc = search_setup_open(&a, out, &s);
    if (rc != DCT_EXIT_OK) {
        search_setup_free(&s);
        return rc;
    }
    dct_calib_point pts[96];
    size_t np = dct_calib_points(s.problem, pts, 96);
    const char *only = cli_get(&a, "stages");
    dct_calib_point stages[32];
    size_t ns = 0;
    for (size_t k = 0; k < np && ns < 32; ++k) {
        if (!pts[k].stage[0]) continue;
        if (only) {
            const char *hit = strstr(only, pts[k].stage);
            size_t len = strlen(pts[k].stage);
            if (!hit || (hit != only && hit[-1] != ',') || (hit[len] != '\0' && hit[len] != ',')) continue;
        }
        stages[ns++] = pts[k];
    }
    const char *unknown = only ? first_unknown_stage(only, pts, np) : NULL;
    if (ns == 0 || unknown) {
        fprintf(stderr, "dctcal compare: --stages '%s': no such life stage%s%.*s%s\n", only ? only : "",
                unknown ? " '" : "", unknown ? (int)strcspn(unknown, ",") : 0, unknown ? unknown : "",
                unknown ? "'" : "");
        search_setup_free(&s);
        return DCT_EXIT_USAGE;
    }
    size_t nt = ns * COMPARE_METHODS;
    dct_calib_task *tasks = calloc(nt, sizeof *tasks);
    if (!tasks) {
        search_setup_free(&s);
        return DCT_EXIT_FAILURE;
    }
    for (size_t i = 0; i < ns; ++i) {
        for (size_t k = 0; k < COMPARE_METHODS; ++k) {
            tasks[i * COMPARE_METHODS + k].point = stages[i];
            tasks[i * COMPARE_METHODS + k].method = compare_methods[k];
        }
    }
    rc = search_run_batch("compare", &s, tasks, nt, false);
    if (rc == DCT_EXIT_OK) {
        char md_path[4096], csv_path[4096], err[512], title[256];
        dct_atomic_file md, csv;
        bool ok = dct_atomic_open(&md, dct_path_join(md_path, sizeof md_path, out, "compare.md")) == DCT_OK;
        ok = ok && dct_atomic_open(&csv, dct_path_join(csv_path, sizeof csv_path, out, "compare.csv")) == DCT_OK;
        if (ok) {
            char sets[1024] = "";
            for (size_t i = 0; i < s.setting_count; ++i) {
                size_t used = strlen(sets);
                snprintf(sets + used, sizeof sets - used, " --set %s", s.settings[i]);
            }
            fprintf(md.fp, "# Method comparison: %s\n\nMade by `dctcal compare %s --fidelity %s%s --out %s` (budget %u evaluations "
                           "per search, seed %lu, %u threads). Gap = (best cost - dense-grid best) / dense-grid best. "
                           "\"To 1 %%\" = real evaluations until the best feasible cost was within 1 %% of the dense-grid "
                           "optimum (- = never).\n",
                    s.problem->name, a.positional[0], fidelity_label(s.fidelity), sets, out, s.problem->calibration.max_evaluations,
                    s.problem->calibration.seed, s.threads);
            fprintf(csv.fp, "stage,method,rise_rate_bar_per_s,max_pressure_bar,cost,feasible,evaluations,cache_hits,"
                            "failed,wall_time_s,gap_to_dense_grid,evaluations_to_1pct,method_status\n");
            for (size_t i = 0; i < ns; ++i) {
                const dct_calib_task *ts = &tasks[i * COMPARE_METHODS];
                double ref = ts[0].search.best.cost;
                fprintf(md.fp, "\n## Stage %s\n\n| method | rise rate (bar/s) | max pressure (bar) | best cost | feasible | "
                               "evaluations | wall time (s) | gap to dense grid | to 1 %% |\n|---|---|---|---|---|---|---|---|---|\n",
                        stages[i].stage);
                for (size_t k = 0; k < COMPARE_METHODS; ++k) {
                    const dct_search_result *r = &ts[k].search;
                    double gap = (r->best.cost - ref) / fabs(ref);
                    size_t to1 = evals_to_target(r, ref);
                    char to1s[32];
                    if (to1) snprintf(to1s, sizeof to1s, "%zu", to1);
                    else snprintf(to1s, sizeof to1s, "-");
                    fprintf(md.fp, "| %s | %.3f | %.3f | %.5f | %s | %zu | %.2f | %+.2f %% | %s |\n", compare_methods[k],
                            r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? "yes" : "no", r->n_evals, r->wall_s,
                            100.0 * gap, to1s);
                    char status[DCT_SEARCH_TEXT_MAX];
                    snprintf(status, sizeof status, "%s", r->method_status);
                    for (char *c = status; *c; ++c) if (*c == ',' || *c == '"') *c = ';';
                    fprintf(csv.fp, "%s,%s,%.10g,%.10g,%.10g,%d,%zu,%zu,%zu,%.6g,%.6g,%zu,%s\n", stages[i].stage,
                            compare_methods[k], r->best.x[0], r->best.x[1], r->best.cost, r->feasible ? 1 : 0, r->n_evals,
                            r->n_cache_hits, r->n_failed, r->wall_s, gap, to1, status);
                }
                snprintf(title, sizeof title, "%s, stage %s: cost surface (%ux%u grid) and evaluated points", s.problem->name,
                         stages[i].stage, s.problem->calibration.dense_grid[0], s.problem->calibration.dense_grid[1]);
                if (write_surface(out, stages[i].stage, ts, s.problem->calibration.dense_grid[0],
                                  s.problem->calibration.dense_grid[1], title, err, sizeof err) != DCT_OK) {
                    fprintf(stderr, "dctcal compare: %s\n", err);
                    rc = DCT_EXIT_FAILURE;
                }
            }
            if (dct_atomic_commit(&md) != DCT_OK || dct_atomic_commit(&csv) != DCT_OK) ok = false;
        }
        if (!ok) {
            fprintf(stderr, "dctcal compare: cannot write the comparison in %s\n", out);
            rc = DCT_EXIT_FAILURE;
        } else if (!s.quiet) {
            printf("wrote %s and %s\n", md_path, csv_path);
        }
    }
    dct_calib_tasks_clear(tasks, nt);
    free(tasks);
    search_setup_free(&s);
    return rc;
}
