// SPDX-License-Identifier: MIT
/// dctcal optimize: one life point, one method, result.json.
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/json.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"

#include "cli/search_cli.h"

/// The fields of an evaluation into obj; false when memory runs out.
static int json_eval(json_t *obj, const dct_eval *e)
{
    // Every number through dct_json_real: null when not finite.
    int ok = dct_json_set(obj, "rise_rate_bar_per_s", dct_json_real(e->x[0], 10));
    ok &= dct_json_set(obj, "max_pressure_bar", dct_json_real(e->x[1], 10));
    ok &= dct_json_set(obj, "cost", dct_json_real(e->cost, 10));
    ok &= dct_json_set(obj, "feasible", json_boolean(e->feasible));
    ok &= dct_json_set(obj, "hub_speed_std_rpm", dct_json_real(e->hub_speed_std_rpm, 10));
    ok &= dct_json_set(obj, "friction_loss_J", dct_json_real(e->friction_loss_j, 10));
    ok &= dct_json_set(obj, "shift_time_s", dct_json_real(e->shift_time_s, 10));
    ok &= dct_json_set(obj, "stick_slip_count", json_integer(e->stick_slip_count));
    ok &= dct_json_set(obj, "status", dct_json_text(dct_status_name(e->status)));
    return ok;
}

/// result.json: the optimum, the run's counters and settings, the full-fidelity check.
static json_t *result_tree(const search_setup *s, const dct_calib_task *task)
{
    const dct_search_result *r = &task->search;
    json_t *root = json_object();
    int ok = dct_json_set(root, "problem", dct_json_text(s->problem->name));
    ok &= dct_json_set(root, "point", dct_json_text(task->point.label));
    ok &= dct_json_set(root, "method", dct_json_text(r->method));
    ok &= dct_json_set(root, "fidelity", dct_json_text(fidelity_label(s->fidelity)));
    ok &= root && json_eval(root, &r->best);
    ok &= dct_json_set(root, "found", json_boolean(r->found));
    ok &= dct_json_set(root, "evaluations", json_integer((json_int_t)r->n_evals));
    ok &= dct_json_set(root, "cache_hits", json_integer((json_int_t)r->n_cache_hits));
    ok &= dct_json_set(root, "failed_evaluations", json_integer((json_int_t)r->n_failed));
    ok &= dct_json_set(root, "wall_time_s", dct_json_real(r->wall_s, 6));
    ok &= dct_json_set(root, "stop_reason", dct_json_text(dct_search_stop_reason_name(r->stop_reason)));
    ok &= dct_json_set(root, "method_status", dct_json_text(r->method_status));
    // jansson's integers stop at 2^63 - 1; a larger seed is written as a number all the same.
    ok &= dct_json_set(root, "seed",
                       r->seed <= (unsigned long)INT64_MAX ? json_integer((json_int_t)r->seed)
                                                           : json_real((double)r->seed));
    json_t *settings = json_array();
    for (size_t i = 0; settings && i < s->setting_count; ++i) {
        ok &= json_array_append_new(settings, dct_json_text(s->settings[i])) == 0;
    }
    ok &= dct_json_set(root, "settings", settings);
    if (task->have_full) {
        json_t *full = json_object();
        ok &= full && json_eval(full, &task->full);
        ok &= dct_json_set(root, "full_fidelity", full);
    }
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

/// result.json into the open atomic file f, committed; false (f aborted) when it failed.
static bool write_result(dct_atomic_file *f, const search_setup *s, const dct_calib_task *task)
{
    json_t *root = result_tree(s, task);
    const size_t flags = JSON_INDENT(2) | JSON_REAL_PRECISION(10);
    bool ok = root && json_dumpf(root, f->fp, flags) == 0 && fputc('\n', f->fp) != EOF;
    json_decref(root);
    if (!ok) {
        dct_atomic_abort(f);
        return false;
    }
    return dct_atomic_commit(f) == DCT_OK;
}

const cli_option cli_optimize_options[] = {
    {"stage", true},      {"life-km", true},       {"method", true}, {"set", true},     {"fidelity", true},
    {"out", true},        {"quiet", false},        {"store", true},  {"resume", false}, {"threads", true},
    {"no-verify", false}, {"shift-control", true}, {NULL, false}};

const char cli_optimize_help[] =
    "usage: dctcal optimize PROBLEM.yaml [--stage S | --life-km KM] [--method M] [--out DIR]\n"
    "\n"
    "Searches one life point and writes DIR/result.json (optimum, cost, feasibility,\n"
    "evaluations, wall time, the four metrics, the method's status, the full-fidelity\n"
    "re-simulation) and DIR/evaluations.csv (every point requested, in order).\n"
    "\n"
    "options:\n"
    "  --stage S          life stage (default: the first)\n"
    "  --life-km KM       a life position instead\n"
    "  --method M         grid | grid:levels | nlopt | nlopt:<ALGORITHM> | ipopt (default: problem)\n"
    "  --set NAME=VALUE   a search parameter (docs/search.md section 5), repeatable\n"
    "  --fidelity F       fast|full (default: problem)\n"
    "  --shift-control M  paper|coordinated (default: problem shift.control)\n"
    "  --out DIR          output folder (default out/optimize)\n"
    "  --resume           reuse the evaluations in the store\n"
    "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
    "  --no-verify        skip the full-fidelity re-simulation\n"
    "  --threads N        simulations at once, 1..64 (default: the machine's cores)\n"
    "  --quiet            print nothing on success\n";

int cmd_optimize(const cli_args *a)
{
    dct_status commit_st = DCT_OK;
    const char *out = cli_get(a, "out") ? cli_get(a, "out") : "out/optimize";
    search_setup s;
    int rc = search_setup_load(a, out, &s);
    dct_calib_task task;
    memset(&task, 0, sizeof task);
    if (rc == DCT_EXIT_OK) rc = search_single_point(a, &s, &task.point);
    if (rc == DCT_EXIT_OK) rc = search_setup_open_store(a, out, &s); // after every check: see search_setup_load
    char err[512];
    dct_outputs outs;
    memset(&outs, 0, sizeof outs);
    if (rc == DCT_EXIT_OK) rc = search_stage_and_run("optimize", out, &s, &outs, &task, 1, !cli_flag(a, "no-verify"));
    if (rc == DCT_EXIT_OK) {
        const dct_search_result *r = &task.search;
        char path[4096];
        dct_atomic_file f;
        if (dct_atomic_open(&f, dct_outputs_path(&outs, "result.json", path, sizeof path)) != DCT_OK) {
            cli_error("dctcal optimize: cannot write %s/result.json\n", cli_path_shown(out));
            rc = DCT_EXIT_FAILURE;
        } else {
            if (!write_result(&f, &s, &task) ||
                write_trials_csv(dct_outputs_path(&outs, "evaluations.csv", path, sizeof path), r) != DCT_OK) {
                cli_error("dctcal optimize: cannot write the results in %s\n", cli_path_shown(out));
                rc = DCT_EXIT_FAILURE;
            } else if ((commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
                cli_error("dctcal optimize: %s\n", err);
                rc = cli_commit_exit(commit_st);
            } else if (!s.quiet) {
                cli_say("%s %s: rise rate %.3f bar/s, max pressure %.3f bar, cost %.4f (%s), %zu evaluations, %.2f s\n",
                        r->method, task.point.label, r->best.x[0], r->best.x[1], r->best.cost,
                        r->feasible ? "feasible" : "INFEASIBLE", r->n_evals, r->wall_s);
            }
        }
    }
    dct_outputs_abort(&outs);
    dct_calib_tasks_clear(&task, 1);
    search_setup_free(&s);
    return rc;
}
