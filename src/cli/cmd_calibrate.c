// SPDX-License-Identifier: MIT
/// dctcal calibrate: the calibration maps over input torque x life and the stage tables.
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli/search_cli.h"
#include "dctcal/fsutil.h"
#include "dctcal/interrupt.h"
#include "dctcal/labelmap.h"
#include "dctcal/outputs.h"
#include "dctcal/tables.h"
#include "dctcal/tables_report.h"
#include "dctcal_revision.h"
#ifdef DCTCAL_HAVE_MPI
#include "calibrate/batch_mpi.h"
#endif

/// What the table rows borrow while the files are written.
typedef struct calib_run {
    dct_calib_level *levels;
    size_t level_count;
    size_t points_per_level; ///< stage points, then life points (search_setup order)
    size_t stage_count, life_count;
    dct_calib_task *tasks; ///< level-major: tasks[l * points_per_level + k]
    size_t task_count;
    size_t *life;  ///< task index of level l's i-th life point
    size_t *stage; ///< task index of level l's s-th stage point
    dct_calib_map_entry *map, *stage_map;
    dct_tables_level *table_levels;
    dct_tables_row *stage_rows, *life_rows;
    size_t rechecks;
    dct_labelmap labels;
    char *note; ///< the tables' note (search_note), owned
} calib_run;

static void run_free(calib_run *r)
{
    if (r->tasks) dct_calib_tasks_clear(r->tasks, r->task_count);
    free(r->tasks);
    free(r->life);
    free(r->stage);
    free(r->map);
    dct_calib_map_entries_clear(r->stage_map, r->level_count * r->stage_count);
    free(r->stage_map);
    free(r->table_levels);
    free(r->stage_rows);
    free(r->life_rows);
    free(r->note);
    dct_calib_levels_free(r->levels, r->level_count);
    memset(r, 0, sizeof *r);
}

/// One row from an evaluation at a point: the metrics, the cost terms, the bounds with the reserve.
static void fill_row(const dct_problem *p, const dct_calib_task *t, const dct_eval *e, const dct_eval *best,
                     dct_tables_row *row)
{
    memset(row, 0, sizeof *row);
    const dct_calib_point *pt = &t->point;
    row->stage = pt->stage[0] ? pt->stage : NULL;
    row->life_km = pt->life_km;
    row->level = pt->level;
    row->rise_rate_bar_per_s = e->x[0];
    row->max_pressure_bar = e->x[1];
    row->cost = e->cost;
    row->best_cost = best->cost;
    row->best_rise_rate_bar_per_s = best->x[0];
    row->best_max_pressure_bar = best->x[1];
    row->feasible = e->feasible;
    row->hub_speed_std_rpm = isfinite(e->hub_speed_std_rpm) ? e->hub_speed_std_rpm : 0.0;
    row->stick_slip_count = e->stick_slip_count;
    row->friction_loss_j = isfinite(e->friction_loss_j) ? e->friction_loss_j : 0.0;
    row->shift_time_s = isfinite(e->shift_time_s) ? e->shift_time_s : p->calibration.limits.max_shift_time_s;
    double terms[4];
    dct_calib_cost_terms_at(p, pt, e, terms);
    row->terms.hub_speed_std = isfinite(terms[0]) ? terms[0] : 0.0;
    row->terms.stick_slip = isfinite(terms[1]) ? terms[1] : 0.0;
    row->terms.friction_loss = isfinite(terms[2]) ? terms[2] : 0.0;
    row->terms.shift_time = isfinite(terms[3]) ? terms[3] : 0.0;
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
    dct_calib_search_bounds(p, lower, upper);
    row->reserve_pressure_bar = pt->reserve_pressure_bar;
    row->bounds.rise_rate_min_bar_per_s = lower[0];
    row->bounds.rise_rate_max_bar_per_s = upper[0];
    row->bounds.max_pressure_min_bar = fmax(lower[1], pt->reserve_pressure_bar);
    row->bounds.max_pressure_max_bar = upper[1];
    double capacity = dct_calib_capacity_nm(p, t->model, pt, e->x[1]);
    row->capacity_ratio = capacity / pt->input_torque_nm;
}

/// The search-fidelity optimum next to its full-fidelity re-simulation.
static dct_status write_verification(const char *path, const dct_calib_task *tasks, size_t n, dct_fidelity fid)
{
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    fprintf(f.fp, "label,stage,life_km,input_torque_Nm,rise_rate_bar_per_s,max_pressure_bar,fidelity,cost,feasible,"
                  "hub_speed_std_rpm,stick_slip_count,friction_loss_J,shift_time_s\n");
    for (size_t k = 0; k < n; ++k) {
        const dct_calib_task *t = &tasks[k];
        const dct_eval *rows[2] = {&t->search.best, t->have_full ? &t->full : NULL};
        const char *fids[2] = {fidelity_label(fid), "full"};
        if (!t->search.found) { // no successful evaluation (no shift synchronised): no optimum to check
            fprintf(f.fp, "%s,%s,%.10g,%.10g,,,%s,,0,,,,\n", t->point.label, t->point.stage,
                    isnan(t->point.life_km) ? -1.0 : t->point.life_km, t->point.input_torque_nm, fids[0]);
            continue;
        }
        for (int i = 0; i < 2; ++i) {
            if (!rows[i]) continue;
            const dct_eval *e = rows[i];
            fprintf(f.fp, "%s,%s,%.10g,%.10g,%.10g,%.10g,%s,%.10g,%d,%.10g,%u,%.10g,%.10g\n", t->point.label,
                    t->point.stage, isnan(t->point.life_km) ? -1.0 : t->point.life_km, t->point.input_torque_nm,
                    e->x[0], e->x[1], fids[i], e->cost, e->feasible ? 1 : 0, e->hub_speed_std_rpm, e->stick_slip_count,
                    e->friction_loss_j, e->shift_time_s);
        }
    }
    return dct_atomic_commit(&f);
}

/// The last second an ISO 8601 date of four year digits names: 9999-12-31T23:59:59Z.
#define EPOCH_MAX 253402300799LL

/// SOURCE_DATE_EPOCH (the reproducible-builds convention: two runs then write identical
/// files) as seconds since 1970, or -1 when it is unset or empty; -2 when it is not decimal
/// digits (no sign, space or hex) within 0 .. EPOCH_MAX. The old reading took "99999999999999999"
/// (gmtime fails: the tables said "created -1126091476-01-00T09:46:39Z") and " 5" silently.
static long long source_date_epoch(void)
{
    const char *epoch = getenv("SOURCE_DATE_EPOCH");
    if (!epoch || !*epoch) return -1;
    size_t len = strlen(epoch);
    if (strspn(epoch, "0123456789") != len || len > 12) return -2;
    long long v = strtoll(epoch, NULL, 10);
    return v <= EPOCH_MAX ? v : -2;
}

/// Refuses a SOURCE_DATE_EPOCH the tables cannot state before anything runs (exit 2, as a
/// malformed option: the convention asks a tool to fail rather than ignore it).
static int check_source_date_epoch(void)
{
    if (source_date_epoch() != -2) return DCT_EXIT_OK;
    cli_error("dctcal calibrate: SOURCE_DATE_EPOCH '%s': expected whole seconds since 1970, decimal digits from 0 to "
              "%lld (9999-12-31T23:59:59Z)\n",
              cli_shown(getenv("SOURCE_DATE_EPOCH")), EPOCH_MAX);
    return DCT_EXIT_USAGE;
}

/// The creation time written into the tables: SOURCE_DATE_EPOCH when set, else now.
static void utc_now(char out[32])
{
    long long epoch = source_date_epoch();
    time_t now = epoch >= 0 ? (time_t)epoch : time(NULL);
    struct tm tm;
    if (!gmtime_r(&now, &tm)) {
        now = 0;
        gmtime_r(&now, &tm);
    }
    strftime(out, 32, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/// The problem's label map (calibration.label_map, relative to the problem file's folder),
/// or the default names; returns an exit code.
static int load_labels(const char *file, const dct_problem *p, dct_labelmap *map)
{
    const char *name = p->calibration.label_map;
    if (!name[0]) {
        dct_labelmap_default(p->calibration.table_prefix, map);
        return DCT_EXIT_OK;
    }
    char path[DCT_PATH_MAX + DCT_CALIBRATION_PATH_MAX];
    const char *slash = strrchr(file, '/');
    if (name[0] == '/' || !slash) {
        snprintf(path, sizeof path, "%s", name);
    } else {
        snprintf(path, sizeof path, "%.*s/%s", (int)(slash - file), file, name);
    }
    char msg[768];
    dct_outputs_protect_input(path);
    dct_status st = dct_labelmap_load(path, map, msg, sizeof msg);
    if (st != DCT_OK) {
        cli_error("dctcal calibrate: label map of %s (calibration.label_map): %s\n", file, msg);
        return st == DCT_ERR_NOMEM ? DCT_EXIT_FAILURE : DCT_EXIT_INPUT;
    }
    return DCT_EXIT_OK;
}

/// The label map's physical limits must hold the search box: every value the search can return
/// is then writable, so no limit refuses the tables after the search (exit 3 now instead).
static int labels_hold_bounds(const dct_problem *p, const dct_labelmap *m)
{
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
    dct_calib_search_bounds(p, lower, upper);
    const dct_labelmap_output_id ids[4] = {DCT_LABELMAP_RISE_RATE_MAP, DCT_LABELMAP_RISE_RATE_STAGE_CURVE,
                                           DCT_LABELMAP_MAX_PRESSURE_MAP, DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE};
    const char *keys[2] = {"shift.rise_rate_bar_per_s", "shift.max_pressure_bar"};
    for (int k = 0; k < 4; ++k) {
        const dct_labelmap_output *o = &m->outputs[ids[k]];
        int v = k < 2 ? 0 : 1;
        if (o->has_limits && (lower[v] < o->min || upper[v] > o->max)) {
            char shown[64], msg[768];
            snprintf(shown, sizeof shown, "[%g, %g]", lower[v], upper[v]);
            dct_problem_key_message(p, keys[v], shown, msg, sizeof msg,
                                    "a search range inside the physical limits [%g, %g] %s of '%s' in the label "
                                    "map %s",
                                    o->min, o->max, o->unit, o->name, m->source);
            cli_error("dctcal calibrate: %s\n", msg);
            return DCT_EXIT_INPUT;
        }
        // A step wider than the search range would store every calibration as the same value.
        if (o->resolution > upper[v] - lower[v]) {
            cli_error("dctcal calibrate: label map %s: outputs.%s.resolution = %g %s: expected a step no wider than "
                      "the search range %s [%.12g, %.12g]\n",
                      m->source, dct_labelmap_output_key(ids[k]), o->resolution, o->unit, keys[v], lower[v], upper[v]);
            return DCT_EXIT_INPUT;
        }
    }
    return DCT_EXIT_OK;
}

/// The maximum pressure an entry may hold is [max(lower bound, reserve), upper bound] (its
/// row's bounds, fill_row): the reserve can make that range narrower than the problem's, so a
/// resolution the whole search range admits (labels_hold_bounds) may have no multiple inside
/// it, and rounding would then store a value below the reserve. Refused now (exit 3), not
/// found after the search.
static int resolution_fits_entry(const dct_problem *p, const dct_labelmap *m, const dct_calib_point *pt, bool is_stage)
{
    dct_labelmap_output_id id = is_stage ? DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE : DCT_LABELMAP_MAX_PRESSURE_MAP;
    const dct_labelmap_output *o = &m->outputs[id];
    double lower[DCT_SEARCH_DIM], upper[DCT_SEARCH_DIM];
    dct_calib_search_bounds(p, lower, upper);
    double lo = fmax(lower[1], pt->reserve_pressure_bar), hi = upper[1];
    if (!(o->resolution > 0.0)) return DCT_EXIT_OK;
    double at_lo = dct_labelmap_stored(o->resolution, lo, lo, hi);
    double at_hi = dct_labelmap_stored(o->resolution, hi, lo, hi);
    if (at_lo >= lo && at_lo <= hi && at_hi >= lo && at_hi <= hi) return DCT_EXIT_OK;
    cli_error("dctcal calibrate: label map %s: outputs.%s.resolution = %g %s: expected a step with a multiple inside "
              "every entry's range of the maximum pressure; at %s and %.4g N m it is [%.6g, %g] %s (its lower bound "
              "is %s) and holds none, so the stored value would cross a bound\n",
              m->source, dct_labelmap_output_key(id), o->resolution, o->unit, pt->label, pt->input_torque_nm, lo, hi,
              o->unit, lo > lower[1] ? "the torque-capacity reserve" : "shift.max_pressure_bar's minimum");
    return DCT_EXIT_INPUT;
}

/// Levels, their points and tasks; refuses a reserve the pressure range cannot give (exit 3).
static int plan(const char *file, search_setup *s, calib_run *r)
{
    char msg[768];
    int rc = check_source_date_epoch();
    if (rc != DCT_EXIT_OK) return rc;
    rc = load_labels(file, s->problem, &r->labels);
    if (rc != DCT_EXIT_OK) {
        return rc;
    }
    if (dct_calib_levels_make(s->problem, s->model, &r->levels, &r->level_count, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal calibrate: %s\n", msg);
        return DCT_EXIT_INPUT;
    }
    r->points_per_level = s->point_count;
    for (size_t k = 0; k < s->point_count; ++k) {
        if (s->points[k].stage[0])
            ++r->stage_count;
        else
            ++r->life_count;
    }
    // The label map's axis sizes are the ECU's: a mismatch is found now, not after the search.
    const size_t counts[DCT_LABELMAP_AXIS_COUNT] = {r->level_count, r->life_count};
    const char *what[DCT_LABELMAP_AXIS_COUNT] = {"calibration.torque_levels", "calibration.life_points_km"};
    for (int ax = 0; ax < DCT_LABELMAP_AXIS_COUNT; ++ax) {
        unsigned want = r->labels.axes[ax].point_count;
        if (want != 0 && want != counts[ax]) {
            char shown[32];
            snprintf(shown, sizeof shown, "%zu points", counts[ax]);
            dct_problem_key_message(s->problem, what[ax], shown, msg, sizeof msg,
                                    "the %u points of the label map's axis '%s' (%s)", want, r->labels.axes[ax].name,
                                    r->labels.source);
            cli_error("dctcal calibrate: %s\n", msg);
            return DCT_EXIT_INPUT;
        }
    }
    rc = labels_hold_bounds(s->problem, &r->labels);
    if (rc != DCT_EXIT_OK) return rc;
    // The tables' label names for these stages, now rather than after the searches.
    const char *stages[DCT_TABLES_MAX_STAGES];
    size_t sc = 0;
    for (size_t k = 0; k < s->point_count && sc < DCT_TABLES_MAX_STAGES; ++k)
        if (s->points[k].stage[0]) stages[sc++] = s->points[k].stage;
    if (!dct_tables_label_names_ok(&r->labels, stages, r->stage_count, msg, sizeof msg)) {
        cli_error("dctcal calibrate: %s\n", msg);
        return DCT_EXIT_INPUT;
    }
    // The smoothing reads directions at the step the maps are stored at.
    s->stored_step[0] = r->labels.outputs[DCT_LABELMAP_RISE_RATE_MAP].resolution;
    s->stored_step[1] = r->labels.outputs[DCT_LABELMAP_MAX_PRESSURE_MAP].resolution;
    r->task_count = r->level_count * r->points_per_level;
    r->tasks = calloc(r->task_count, sizeof *r->tasks);
    r->life = calloc(r->level_count * r->life_count + 1, sizeof *r->life);
    r->map = calloc(r->level_count * r->life_count + 1, sizeof *r->map);
    r->stage = calloc(r->level_count * r->stage_count + 1, sizeof *r->stage);
    r->stage_map = calloc(r->level_count * r->stage_count + 1, sizeof *r->stage_map);
    if (!r->tasks || !r->life || !r->map || !r->stage || !r->stage_map) {
        cli_error("dctcal calibrate: out of memory for %zu table entries\n", r->task_count);
        return DCT_EXIT_FAILURE;
    }
    const dct_control_range *mp = &s->problem->shift->max_pressure_bar;
    for (size_t l = 0; l < r->level_count; ++l) {
        size_t li = 0, si = 0;
        for (size_t k = 0; k < r->points_per_level; ++k) {
            dct_calib_task *t = &r->tasks[l * r->points_per_level + k];
            dct_calib_point_at_level(s->problem, &s->points[k], (unsigned)l, &r->levels[l], &t->point);
            t->model = r->levels[l].model;
            if (!s->points[k].stage[0])
                r->life[l * r->life_count + li++] = l * r->points_per_level + k;
            else
                r->stage[l * r->stage_count + si++] = l * r->points_per_level + k;
            double reserve = t->point.reserve_pressure_bar;
            if (!(reserve < mp->max)) {
                dct_problem_key_message(s->problem, "calibration.torque_reserve_factor", NULL, msg, sizeof msg,
                                        "a reserve the clutch can give: at %s and %.4g N m it needs %.3g bar, above "
                                        "shift.max_pressure_bar's upper bound %g bar",
                                        t->point.label, t->point.input_torque_nm, reserve, mp->max);
                cli_error("dctcal calibrate: %s\n", msg);
                return DCT_EXIT_INPUT;
            }
            rc = resolution_fits_entry(s->problem, &r->labels, &t->point, s->points[k].stage[0] != '\0');
            if (rc != DCT_EXIT_OK) return rc;
        }
    }
    return DCT_EXIT_OK;
}

/// The first life entry of level l that shares stage task k's search (a life point on the
/// stage's plateau), or NULL: the stage row then holds the map's calibration there, so the
/// stage table and the map never disagree at the same friction.
static const dct_calib_map_entry *shared_life_entry(const calib_run *r, size_t l, size_t k)
{
    const dct_calib_task *stage = &r->tasks[k];
    size_t root = stage->same_as >= 0 ? (size_t)stage->same_as : k;
    for (size_t i = 0; i < r->life_count; ++i) {
        const dct_calib_task *t = &r->tasks[r->life[l * r->life_count + i]];
        size_t t_root = t->same_as >= 0 ? (size_t)t->same_as : r->life[l * r->life_count + i];
        if (t_root == root) return &r->map[l * r->life_count + i];
    }
    return NULL;
}

/// The table rows: stage rows from each search's optimum, life rows from the smoothed maps.
static int build_rows(const search_setup *s, calib_run *r)
{
    r->table_levels = calloc(r->level_count, sizeof *r->table_levels);
    r->stage_rows = calloc(r->level_count * r->stage_count + 1, sizeof *r->stage_rows);
    r->life_rows = calloc(r->level_count * r->life_count + 1, sizeof *r->life_rows);
    if (!r->table_levels || !r->stage_rows || !r->life_rows) {
        cli_error("dctcal calibrate: out of memory for the tables\n");
        return DCT_EXIT_FAILURE;
    }
    for (size_t l = 0; l < r->level_count; ++l) {
        const dct_calib_level *lv = &r->levels[l];
        dct_tables_level *tl = &r->table_levels[l];
        tl->input_torque_nm = lv->input_torque_nm;
        tl->throttle = lv->throttle;
        tl->ref_hub_speed_std_rpm = lv->reference.hub_speed_std_rpm;
        tl->ref_stick_slip_count = lv->reference.stick_slip_count;
        tl->ref_friction_loss_j = lv->reference.friction_loss_J;
        tl->ref_shift_time_s = lv->reference.shift_time_s;
        tl->max_friction_loss_j = lv->limits.max_friction_loss_J;
        tl->max_shift_time_s = lv->limits.max_shift_time_s;
        size_t si = 0, li = 0;
        for (size_t k = 0; k < r->points_per_level; ++k) {
            const dct_calib_task *t = &r->tasks[l * r->points_per_level + k];
            if (t->point.stage[0]) {
                const dct_calib_map_entry *m = shared_life_entry(r, l, l * r->points_per_level + k);
                if (!m) m = &r->stage_map[l * r->stage_count + si];
                fill_row(s->problem, t, &m->chosen, &m->best, &r->stage_rows[l * r->stage_count + si]);
                ++si;
            } else {
                const dct_calib_map_entry *m = &r->map[l * r->life_count + li];
                fill_row(s->problem, t, &m->chosen, &m->best, &r->life_rows[l * r->life_count + li]);
                ++li;
            }
        }
    }
    return DCT_EXIT_OK;
}

const cli_option cli_calibrate_options[] = {{"out", true},           {"method", true},  {"set", true},
                                            {"fidelity", true},      {"threads", true}, {"resume", false},
                                            {"quiet", false},        {"store", true},   {"no-verify", false},
                                            {"shift-control", true}, {NULL, false}};

const char cli_calibrate_help[] =
    "usage: dctcal calibrate PROBLEM.yaml [options]\n"
    "\n"
    "Searches the optimal on-coming rise rate and maximum pressure for every life stage and\n"
    "every life point of the problem's calibration section, at every input-torque level\n"
    "(calibration.torque_levels), in parallel; makes each level's curves over life smooth\n"
    "(docs/calibration.md) and writes to DIR (docs/tables.md):\n"
    "  calibration.csv, calibration.json, calibration.dcm, calibration.cdfx\n"
    "  life.png                 the maps as curves over life, one per torque level\n"
    "  pareto_<stage>.png       every calibration simulated at the stage (docs/report.md)\n"
    "  report.html              tables, pictures, warnings and provenance in one file\n"
    "  full_fidelity_check.csv  each search's optimum re-simulated at full fidelity\n"
    "  evaluations.sqlite       every evaluation, written as it completes (for --resume)\n"
    "\n"
    "options:\n"
    "  --out DIR          output folder (default calibration)\n"
    "  --method M         grid | grid:levels | nlopt | nlopt:<ALGORITHM> | ipopt (default: problem)\n"
    "  --set NAME=VALUE   a search parameter (docs/search.md section 5), repeatable;\n"
    "                     warm_start=true / noise_stop=true switch on the warm starts\n"
    "                     between neighbouring entries / the noise-tied stop (off by default)\n"
    "  --fidelity F       search fidelity, fast|full (default: problem, fast)\n"
    "  --shift-control M  paper|coordinated (default: problem shift.control)\n"
    "  --threads N        parallel points (default: all cores)\n"
    "  --resume           continue a batch that was stopped: nothing finished is recomputed\n"
    "  --store PATH       evaluation store (default DIR/evaluations.sqlite)\n"
    "  --no-verify        skip the full-fidelity re-simulation of each optimum\n"
    "  --quiet            no progress output\n"
    "Ctrl-C (SIGINT) or SIGTERM stops after the evaluations in flight (a second one at once); no\n"
    "result file is written, the store keeps what was done: run again with --resume.\n";

/// The pictures (life curves, a Pareto view per stage) and report.html; returns an exit code.
static int write_pictures_and_report(const search_setup *s, const calib_run *r, const dct_tables *t,
                                     const dct_outputs *outs, const char *warnings)
{
    enum {
        MAX_PICTURES = 64
    };
    static char paths[MAX_PICTURES][4096];
    static char captions[MAX_PICTURES][256];
    const char *path_ptr[MAX_PICTURES], *caption_ptr[MAX_PICTURES];
    size_t n_pictures = 0;
    char msg[1024];
    dct_outputs_path(outs, "life.png", paths[0], sizeof paths[0]);
    if (dct_tables_plot_life(t, paths[0], msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal calibrate: %s\n", msg);
        return DCT_EXIT_FAILURE;
    }
    snprintf(captions[0], sizeof captions[0],
             "Rise rate and maximum pressure over life at each input-torque level: the table (lines), each "
             "entry's own best (open circles), the search bounds with the torque-capacity reserve (dashed)");
    n_pictures = 1;
    for (size_t st = 0; st < r->stage_count && n_pictures < MAX_PICTURES; ++st) {
        // Every calibration simulated at the stage, its searches' and the re-simulations the
        // table chooses from, so the table's point lies in the cloud it was chosen from.
        const dct_eval *per_level[DCT_CALIBRATION_MAX_TORQUE_LEVELS];
        size_t counts[DCT_CALIBRATION_MAX_TORQUE_LEVELS];
        for (size_t l = 0; l < r->level_count; ++l) {
            const dct_calib_map_entry *m = &r->stage_map[l * r->stage_count + st];
            per_level[l] = m->evals;
            counts[l] = m->eval_count;
        }
        const char *stage = r->stage_rows[st].stage;
        char name[128];
        snprintf(name, sizeof name, "pareto_%s.png", stage);
        dct_outputs_path(outs, name, paths[n_pictures], sizeof paths[n_pictures]);
        if (dct_tables_plot_pareto(t, st, per_level, counts, paths[n_pictures], msg, sizeof msg) != DCT_OK) {
            cli_error("dctcal calibrate: %s\n", msg);
            return DCT_EXIT_FAILURE;
        }
        snprintf(captions[n_pictures], sizeof captions[n_pictures],
                 "Stage %s: every calibration simulated there (its searches and the smoothing's "
                 "re-simulations), hub-speed std against friction loss, shift time as colour; the table's point "
                 "marked",
                 stage);
        ++n_pictures;
    }
    for (size_t i = 0; i < n_pictures; ++i) {
        path_ptr[i] = paths[i];
        caption_ptr[i] = captions[i];
    }
    char html[4096];
    dct_outputs_path(outs, "report.html", html, sizeof html);
    if (dct_tables_write_report(t, html, path_ptr, caption_ptr, n_pictures, warnings, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal calibrate: %s\n", msg);
        return DCT_EXIT_FAILURE;
    }
    (void)s;
    return DCT_EXIT_OK;
}

/// The tables' note: the run, the search settings in effect (warm starts, the noise-tied stop
/// and its cost noise) and every --set as given.
/// The note, whole (every --set as given, however long), or NULL when out of memory.
static char *search_note(const search_setup *s)
{
    dct_search_def def;
    bool ok = search_setup_def(s, s->method, &def);
    size_t size = 512;
    for (size_t i = 0; i < s->setting_count; ++i) size += strlen(s->settings[i]) + 8;
    char *out = malloc(size);
    if (!out) return NULL;
    int n = snprintf(out, size, "dctcal calibrate; search: ");
    if (ok) {
        n += snprintf(out + n, size - (size_t)n, "warm starts %s, noise-tied stop %s (cost noise %g)",
                      def.warm_start ? "on" : "off", def.noise_stop ? "on" : "off", def.cost_noise_rel);
    }
    for (size_t i = 0; i < s->setting_count; ++i) {
        n += snprintf(out + n, size - (size_t)n, "%s--set %s", i ? " " : ", given ", s->settings[i]);
    }
    snprintf(out + n, size - (size_t)n,
             "; the search fidelity made these tables, full_fidelity_check.csv re-simulates each search's optimum "
             "at full fidelity");
    return out;
}

const char *const cli_calibrate_result_names[] = {"calibration.csv",
                                                  "calibration.json",
                                                  "calibration.dcm",
                                                  "calibration.cdfx",
                                                  "full_fidelity_check.csv",
                                                  "life.png",
                                                  "report.html",
                                                  "evaluations.sqlite",
                                                  "evaluations.sqlite-wal",
                                                  "evaluations.sqlite-shm",
                                                  NULL}; // and pareto_<stage>.png per stage

/// Writes the tables and the check file into the staging folder; returns an exit code.
static int write_outputs(const cli_args *a, search_setup *s, calib_run *r, dct_outputs *outs)
{
    const dct_problem *p = s->problem;
    char created[32], version[160], sha[65], path[4096];
    utc_now(created);
    snprintf(version, sizeof version, "dctcal %s (git %s)", DCTCAL_VERSION, DCTCAL_GIT_REVISION);
    dct_bytes_sha256(p->source_bytes, p->source_length, sha); // the bytes the run was made from
    dct_tables t = dct_tables_default();
    t.problem = p->name;
    t.method = s->method ? s->method : p->calibration.method;
    t.fidelity = fidelity_label(s->fidelity);
    t.seed = p->calibration.seed;
    dct_search_def run_def; // the seed the searches ran with: a --set seed=N replaces the problem's
    if (search_setup_def(s, s->method, &run_def)) t.seed = run_def.seed;
    t.git_revision = DCTCAL_GIT_REVISION;
    // The strategies and every --set change the tables without changing the problem file, so
    // the note says which were in effect.
    free(r->note);
    r->note = search_note(s);
    if (!r->note) {
        cli_error("dctcal calibrate: out of memory writing the tables' note\n");
        return DCT_EXIT_FAILURE;
    }
    t.note = r->note;
    t.label_prefix = p->calibration.table_prefix;
    t.labels = &r->labels;
    t.provenance.created_utc = created;
    t.provenance.version = version;
    t.provenance.problem_path = a->positional[0];
    t.provenance.problem_sha256 = sha;
    const dct_calibration_weights *w = &p->calibration.weights;
    t.provenance.weight_hub_speed_std = w->hub_speed_std;
    t.provenance.weight_stick_slip = w->stick_slip;
    t.provenance.weight_friction_loss = w->friction_loss;
    t.provenance.weight_shift_time = w->shift_time;
    t.provenance.weight_self_excitation = w->self_excitation;
    t.provenance.weight_shuffle = w->shuffle;
    t.provenance.reserve_factor = p->calibration.torque_reserve_factor;
    t.provenance.smoothing_weight = p->calibration.smoothing_weight;
    char smoothing[256];
    snprintf(smoothing, sizeof smoothing,
             "least summed cost along life from each entry's simulated calibrations and its neighbours' optima "
             "(%zu re-simulations), penalty weight %g on (change/range)^2",
             r->rechecks, p->calibration.smoothing_weight);
    t.provenance.smoothing = smoothing;
    t.levels = r->table_levels;
    t.level_count = r->level_count;
    t.stage_rows = r->stage_rows;
    t.stage_count = r->stage_count;
    t.life_rows = r->life_rows;
    t.life_count = r->life_count;
    static char report[65536];
    dct_status st = dct_tables_write_all(&t, outs->stage, report, sizeof report);
    if (st != DCT_OK) {
        cli_error("dctcal calibrate: the tables were not written:\n%s\n", report);
        return DCT_EXIT_FAILURE;
    }
    // The findings only: the report's "wrote" lines name the staging folder, not where the
    // files land (and would make report.html differ from run to run).
    static char findings[65536];
    size_t used = 0, dropped = 0;
    for (const char *line = report; *line;) {
        size_t n = strcspn(line, "\n");
        if (strncmp(line, "warning:", 8) == 0 || strncmp(line, "check:", 6) == 0) {
            if (used + n + 256 < sizeof findings) { // room kept for the line that counts the rest
                memcpy(findings + used, line, n);
                used += n;
                findings[used++] = '\n';
            } else {
                ++dropped;
            }
        }
        line += n + (line[n] == '\n');
    }
    if (dropped)
        used += (size_t)snprintf(findings + used, sizeof findings - used,
                                 "warning: %zu more findings are not shown (the summary holds 64 KiB)\n", dropped);
    findings[used] = '\0';
    if (strstr(findings, "warning:") && !s->quiet) cli_error("%s", findings);
    int rc = write_pictures_and_report(s, r, &t, outs, findings);
    if (rc != DCT_EXIT_OK) return rc;
    if (write_verification(dct_outputs_path(outs, "full_fidelity_check.csv", path, sizeof path), r->tasks,
                           r->task_count, s->fidelity) != DCT_OK) {
        cli_error("dctcal calibrate: cannot write %s/full_fidelity_check.csv\n", cli_get(a, "out"));
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

#ifdef DCTCAL_HAVE_MPI
static bool mpi_log_ranks; ///< rank 0 prints each rank's share (not with --quiet)

/// Rank 0's batch: the searches spread over the ranks (docs/mpi.md).
static dct_status mpi_batch(const dct_calib_batch *b, dct_calib_task *tasks, size_t n, char *msg, size_t msg_size)
{
    return dct_calib_run_batch_mpi(b, tasks, n, mpi_log_ranks ? stderr : NULL, msg, msg_size);
}

/// A worker rank: the same plan as rank 0, then the tasks it is sent; no file is written.
static int mpi_work(const cli_args *a, search_setup *s, calib_run *r)
{
    dct_calib_batch b = search_batch(s);
    b.store = NULL; // rank 0 keeps the one store
    b.verify_full = !cli_flag(a, "no-verify");
    char msg[512];
    dct_interrupt_defer(true);
    dct_status st = dct_calib_mpi_worker(&b, r->tasks, r->task_count, msg, sizeof msg);
    dct_interrupt_defer(false);
    if (st != DCT_OK) {
        cli_error("dctcal calibrate: MPI worker: %s\n", msg);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}
#endif

/// Sends stderr to /dev/null; returns the saved descriptor (-1 if none).
static int quiet_stderr(void)
{
    fflush(stderr);
    int saved = dup(STDERR_FILENO);
    int null_fd = open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved >= 0 && null_fd >= 0) dup2(null_fd, STDERR_FILENO);
    if (null_fd >= 0) close(null_fd);
    return saved;
}

static void restore_stderr(int saved)
{
    if (saved < 0) return;
    fflush(stderr);
    dup2(saved, STDERR_FILENO);
    close(saved);
}

/// Rank 0 (or the one process): the batch, the smoothing and the tables.
static int calibrate_main(const cli_args *a, const char *out, search_setup *s, calib_run *r)
{
    dct_status commit_st = DCT_OK;
    dct_outputs outs;
    int rc = search_stage_and_run("calibrate", out, s, &outs, r->tasks, r->task_count, !cli_flag(a, "no-verify"));
    if (rc == DCT_EXIT_OK)
        rc = search_smooth_maps("calibrate", s, r->tasks, r->life, r->level_count, r->life_count, r->stage,
                                r->stage_count, r->map, r->stage_map, &r->rechecks);
    if (rc == DCT_EXIT_OK) rc = build_rows(s, r);
    if (rc == DCT_EXIT_OK) rc = write_outputs(a, s, r, &outs);
    char err[512];
    if (rc == DCT_EXIT_OK && (commit_st = dct_outputs_commit(&outs, err, sizeof err)) != DCT_OK) {
        cli_error("dctcal calibrate: %s\n", err);
        rc = cli_commit_exit(commit_st);
    }
    if (rc == DCT_EXIT_OK && !s->quiet) {
        cli_say("wrote the calibration tables of %s (%zu torque levels x %zu stages and %zu life points) to %s/\n",
                s->problem->name, r->level_count, r->stage_count, r->life_count, cli_path_shown(out));
    }
    dct_outputs_abort(&outs);
    return rc;
}

int cli_calibrate_check(const cli_args *a)
{
    const char *out = cli_get(a, "out") ? cli_get(a, "out") : "calibration";
    search_setup s;
    calib_run r;
    memset(&r, 0, sizeof r);
    int rc = search_setup_load(a, out, &s);
    if (rc == DCT_EXIT_OK) rc = plan(a->positional[0], &s, &r);
    run_free(&r);
    search_setup_free(&s);
    return rc;
}

int cmd_calibrate(const cli_args *a)
{
    const char *out = cli_get(a, "out") ? cli_get(a, "out") : "calibration";
    int rank = 0, ranks = 1;
#ifdef DCTCAL_HAVE_MPI
    bool mpi = dct_mpi_begin(&rank, &ranks);
#else
    bool mpi = false;
#endif
    // The workers load the same file: only rank 0 tells the user what is wrong with it.
    int saved_stderr = rank > 0 ? quiet_stderr() : -1;
    search_setup s;
    calib_run r;
    memset(&r, 0, sizeof r);
    int rc = search_setup_load(a, out, &s);
    if (rc == DCT_EXIT_OK) rc = plan(a->positional[0], &s, &r);
    // Only rank 0 touches the output folder and the store.
    if (rc == DCT_EXIT_OK && rank == 0) rc = search_setup_open_store(a, out, &s);
    restore_stderr(saved_stderr);
#ifdef DCTCAL_HAVE_MPI
    if (mpi) {
        // Every rank stops on any rank's set-up failure; rank 0 said why (the others load the
        // same file, so they fail alike).
        rc = dct_mpi_agree(rc);
        mpi_log_ranks = !s.quiet;
        s.run_batch = mpi_batch;
        if (rc == DCT_EXIT_OK) rc = rank == 0 ? calibrate_main(a, out, &s, &r) : mpi_work(a, &s, &r);
    } else if (rc == DCT_EXIT_OK) {
        rc = calibrate_main(a, out, &s, &r);
    }
#else
    if (rc == DCT_EXIT_OK) rc = calibrate_main(a, out, &s, &r);
#endif
    run_free(&r);
    search_setup_free(&s);
#ifdef DCTCAL_HAVE_MPI
    dct_mpi_end();
#endif
    (void)mpi;
    (void)ranks;
    return rc;
}
