// SPDX-License-Identifier: MIT
/// dctcal recalibrate: from a vehicle's measured shifts to the table entries that vehicle needs
/// (docs/recalibrate.md). identify + diagnose, the vehicle's problem file, then the same
/// calibration as `dctcal calibrate` on it and on the nominal plant at the same axes.
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <jansson.h>

#include "base/mpi_launch.h"
#include "cli/cli.h"
#include "cli/search_cli.h"
#include "dctcal/calibrate.h"
#include "dctcal/controller_id.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"
#include "dctcal/recalibrate.h"

const cli_option cli_recalibrate_options[] = {
    {"out", true}, {"fidelity", true},   {"threads", true}, {"fit-evaluations", true}, {"method", true},
    {"set", true}, {"no-verify", false}, {"quiet", false},  {"problem-only", false},   {NULL, false}};

const char cli_recalibrate_help[] =
    "usage: dctcal recalibrate PROBLEM.yaml MEASURED.csv [MORE.csv ...] --out DIR\n"
    "\n"
    "The calibration one vehicle needs, from its measured shifts: identifies the clutch's friction\n"
    "state and life (dctcal identify), diagnoses the unmodelled effect with the plant's fitted\n"
    "factors at that life (dctcal diagnose), writes DIR/problem.yaml (the problem with the fitted\n"
    "friction, plant factors and effect, and the logged controller; the calibration axes stay the\n"
    "TCU's breakpoints) and DIR/nominal/problem.yaml (the nominal plant, the same controller and\n"
    "axes), and calibrates both as dctcal calibrate does (DIR/calibration.{csv,json,dcm,cdfx} and\n"
    "DIR/nominal/...). Then DIR/recalibration.md and .json: the nominal and the recalibrated entry\n"
    "read between the breakpoints at the vehicle's life and input torque, the cost of each on the\n"
    "vehicle's model and on the nominal one, and the diagnosis that\n"
    "drove the change. DIR/identify/ and DIR/diagnosis/ hold the two reports. Written in that\n"
    "order: recalibration.md appears last, only when everything before it succeeded.\n"
    "\n"
    "options: --fidelity fast|full of the identification and diagnosis (default fast),\n"
    "         --threads N (default 2), --fit-evaluations N (default 48),\n"
    "         --method M and --set NAME=VALUE (repeatable): the calibrations' search, as for\n"
    "         dctcal calibrate; --no-verify (no full-fidelity re-check of the optima), --quiet,\n"
    "         --problem-only (stop after the two problem files and the reports: no tables)\n";

typedef dct_recal_entry entry;

enum {
    PASSED_MAX = 64
};

/// The command line of `dctcal calibrate PROBLEM --out DIR` with the user's search options
/// (--method, --set, --threads, --no-verify, --quiet); keys and values hold PASSED_MAX entries.
static cli_args calibrate_args(const cli_args *a, const char *command, const char **problem, const char *dir,
                               const char **keys, const char **values)
{
    int n = 0;
    keys[n] = "out";
    values[n++] = dir;
    for (int i = 0; i < a->option_count && n < PASSED_MAX; ++i) {
        const char *k = a->keys[i];
        if (strcmp(k, "method") == 0 || strcmp(k, "set") == 0 || strcmp(k, "no-verify") == 0 ||
            strcmp(k, "quiet") == 0 || strcmp(k, "threads") == 0) {
            keys[n] = k;
            values[n++] = a->values[i];
        }
    }
    cli_args c = {command, problem, 1, keys, values, n};
    return c;
}

/// Prints " s" as one word of a POSIX shell: as is when no character of it is special to a shell,
/// else in single quotes (a quote inside as '\''), so that a printed command can be pasted.
static void say_shell_word(const char *s)
{
    bool plain = *s != '\0';
    for (const char *c = s; *c; ++c) plain = plain && (isalnum((unsigned char)*c) || strchr("@%+=:,./-_", *c) != NULL);
    if (plain) {
        cli_error(" %s", s);
        return;
    }
    cli_error(" '");
    for (const char *c = s; *c;) {
        size_t run = strcspn(c, "'");
        if (run > 0) cli_error("%.*s", (int)run, c);
        c += run;
        if (*c == '\'') {
            cli_error("'\\''"); // close, an escaped quote, open again
            ++c;
        }
    }
    cli_error("'");
}

/// Prints the line "  dctcal calibrate PROBLEM --out DIR --resume OPTIONS" that finishes an
/// interrupted calibration: the options this run gave it (calibrate_args), each word quoted.
static void say_resume_command(const cli_args *a, const char *problem, const char *dir)
{
    const char *keys[PASSED_MAX], *values[PASSED_MAX];
    cli_args c = calibrate_args(a, "calibrate", &problem, dir, keys, values);
    cli_error("  dctcal calibrate");
    say_shell_word(problem);
    for (int i = 0; i < c.option_count; ++i) {
        cli_error(" --%s", c.keys[i]);
        if (c.values[i]) say_shell_word(c.values[i]);
        if (i == 0) cli_error(" --resume"); // c.keys[0] is "out"
    }
    cli_error("\n");
}

/// Runs `dctcal calibrate PROBLEM --out DIR` in this process.
static int run_calibrate(const cli_args *a, const char *problem, const char *dir)
{
    const char *keys[PASSED_MAX], *values[PASSED_MAX];
    cli_args c = calibrate_args(a, "calibrate", &problem, dir, keys, values);
    return cmd_calibrate(&c);
}

/// The search options and the calibration set-up (label map, torque levels, reserve) checked on
/// the nominal problem before anything runs (the vehicle's problem has the same calibration
/// section), so a bad --set (exit 2) or a label map that does not fit the axes (exit 3) fails at
/// once, not after the fit.
static int check_search_options(const cli_args *a, const char *problem, const char *dir)
{
    const char *keys[PASSED_MAX], *values[PASSED_MAX];
    if (a->option_count >= PASSED_MAX) {
        cli_error("dctcal recalibrate: at most %d options\n", PASSED_MAX - 1);
        return DCT_EXIT_USAGE;
    }
    cli_args c = calibrate_args(a, "recalibrate", &problem, dir, keys, values);
    return cli_calibrate_check(&c);
}

/// Where v lies on an increasing axis of n points: the lower index and the weight of the upper,
/// held at the ends (a TCU does not extrapolate its maps).
static void bracket(const double *axis, size_t n, double v, size_t *lo, double *w)
{
    *lo = 0;
    *w = 0.0;
    if (n < 2 || v <= axis[0]) return;
    if (v >= axis[n - 1]) {
        *lo = n - 2;
        *w = 1.0;
        return;
    }
    while (*lo + 2 < n && v > axis[*lo + 1]) ++*lo;
    *w = (v - axis[*lo]) / (axis[*lo + 1] - axis[*lo]);
}

enum {
    MAX_LEVELS = DCT_CALIBRATION_MAX_TORQUE_LEVELS,
    MAX_LIFE = DCT_CALIBRATION_MAX_LIFE_POINTS
};

/// A map as calibration.json holds it: the torque and life breakpoints and each entry's
/// (rise rate, max pressure).
typedef struct table {
    size_t levels, lives;
    double torque[MAX_LEVELS], life[MAX_LIFE], x[MAX_LEVELS][MAX_LIFE][2];
} table;

/// Reads DIR/calibration.json (the file calibrate wrote, docs/tables.md).
static bool read_table(const char *dir, table *t)
{
    char path[DCT_PATH_MAX];
    snprintf(path, sizeof path, "%s/calibration.json", dir);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    json_t *levels = root ? json_object_get(root, "levels") : NULL, *rows = root ? json_object_get(root, "life") : NULL;
    memset(t, 0, sizeof *t);
    t->levels = json_array_size(levels);
    bool ok = t->levels >= 1 && t->levels <= MAX_LEVELS && rows;
    for (size_t l = 0; ok && l < t->levels; ++l)
        t->torque[l] = json_number_value(json_object_get(json_array_get(levels, l), "input_torque_nm"));
    for (size_t i = 0; ok && i < json_array_size(rows); ++i) {
        json_t *r = json_array_get(rows, i);
        json_int_t l = json_integer_value(json_object_get(r, "level"));
        double km = json_number_value(json_object_get(r, "life_km"));
        size_t k = 0;
        while (k < t->lives && t->life[k] != km) ++k;
        if (k == t->lives) {
            ok = t->lives < MAX_LIFE && l == 0; // level 0 lists every life point first
            if (!ok) break;
            t->life[t->lives++] = km;
        }
        ok = l >= 0 && (size_t)l < t->levels;
        if (!ok) break;
        t->x[l][k][0] = json_number_value(json_object_get(r, "rise_rate_bar_per_s"));
        t->x[l][k][1] = json_number_value(json_object_get(r, "max_pressure_bar"));
    }
    json_decref(root);
    if (!ok || t->lives == 0)
        cli_error("dctcal recalibrate: %s: not a calibration table this command can read (docs/tables.md)\n", path);
    return ok && t->lives > 0;
}

/// The map at (torque, life) as the TCU reads it: bilinear between the breakpoints, held at the
/// axes' ends. Without a torque (no torque column), the first level.
static bool table_at(const table *t, double torque_nm, double life_km, double x[2])
{
    size_t l0, k0;
    double wl, wk;
    bracket(t->torque, t->levels, isfinite(torque_nm) ? torque_nm : t->torque[0], &l0, &wl);
    bracket(t->life, t->lives, life_km, &k0, &wk);
    size_t l1 = t->levels > 1 ? l0 + 1 : l0, k1 = t->lives > 1 ? k0 + 1 : k0;
    for (int d = 0; d < 2; ++d) {
        double lo = (1.0 - wk) * t->x[l0][k0][d] + wk * t->x[l0][k1][d];
        double hi = (1.0 - wk) * t->x[l1][k0][d] + wk * t->x[l1][k1][d];
        x[d] = (1.0 - wl) * lo + wl * hi;
    }
    return isfinite(x[0]) && isfinite(x[1]);
}

/// Both tables' entries at the vehicle's point, and their curves over life at its torque.
static bool read_entries(const char *out, const char *nominal_dir, const dct_recal_vehicle *v, entry *nominal,
                         entry *recal, dct_recal_curves *curves)
{
    static table tn, tr; // 100 kB each
    if (!read_table(out, &tr) || !read_table(nominal_dir, &tn)) return false;
    bool ok = table_at(&tr, v->entry_torque_nm, v->life_km, recal->x) &&
              table_at(&tn, v->entry_torque_nm, v->life_km, nominal->x);
    curves->count = tr.lives;
    for (size_t k = 0; ok && k < tr.lives; ++k) {
        curves->life_km[k] = tr.life[k];
        ok = table_at(&tr, v->entry_torque_nm, tr.life[k], curves->recalibrated[k]) &&
             table_at(&tn, v->entry_torque_nm, tr.life[k], curves->nominal[k]);
    }
    if (!ok)
        cli_error("dctcal recalibrate: the tables in %s and %s do not hold finite entries\n", cli_path_shown(out),
                  nominal_dir);
    return ok;
}

/// Simulates the entries on the problem file `path` at the vehicle's operating point: its life
/// and its input torque (one torque level there, with the references and limits of the file's
/// nearest level; NAN: the shift's own throttle).
static int evaluate_on(const char *path, double torque_nm, double life_km, entry *entries, size_t n, bool vehicle)
{
    dct_problem *p = NULL;
    dct_model *m = NULL;
    int rc = cli_load_problem(path, &p, &m);
    if (rc != DCT_EXIT_OK) return rc;
    dct_calibration_def *cal = &p->calibration;
    if (isfinite(torque_nm)) {
        dct_calibration_level level = {torque_nm, cal->reference, cal->limits};
        for (unsigned i = 0; i < cal->torque_level_count; ++i) {
            if (i == 0 ||
                fabs(cal->torque_levels[i].input_torque_Nm - torque_nm) < fabs(level.input_torque_Nm - torque_nm)) {
                level = cal->torque_levels[i];
            }
        }
        level.input_torque_Nm = torque_nm;
        cal->torque_levels[0] = level;
        cal->torque_level_count = 1;
    } else {
        cal->torque_level_count = 0;
    }
    dct_calib_level *levels = NULL;
    size_t level_count = 0;
    char msg[512];
    if (dct_calib_levels_make(p, m, &levels, &level_count, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal recalibrate: the vehicle's operating point: %s\n", msg);
        rc = DCT_EXIT_INPUT;
    }
    for (size_t i = 0; rc == DCT_EXIT_OK && i < n; ++i) {
        dct_calib_point base, pt;
        dct_calib_life_point(life_km, &base);
        dct_calib_point_at_level(p, &base, 0, &levels[0], &pt);
        dct_calib_objective obj = {
            p, levels[0].model, pt,
            p->calibration.fidelity == DCT_CALIB_FIDELITY_FULL ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST, 0.0};
        dct_eval *e = vehicle ? &entries[i].on_vehicle : &entries[i].on_nominal;
        memset(e, 0, sizeof *e);
        e->x[0] = entries[i].x[0];
        e->x[1] = entries[i].x[1];
        e->status = dct_calib_evaluate(&obj, entries[i].x, e);
        if (e->status != DCT_OK) e->cost = p->calibration.failure_penalty;
        e->feasible = e->status == DCT_OK && e->g[0] <= 0.0 && e->g[1] <= 0.0;
    }
    dct_calib_levels_free(levels, level_count);
    dct_model_destroy(m);
    dct_problem_free(p);
    return rc;
}

/// The joint estimate: the friction state identified again with the diagnosed effect switched on
/// in the plant (the problem's `effects`, carried into every replay and nuisance model), since an
/// effect the fit leaves out is absorbed by the friction it trades off against (docs/identify.md
/// §3). With no plant effect named, the first identification stands.
static dct_status identify_jointly(const dct_diag_def *def, dct_measured **shifts, size_t n, const dct_diag_report *dg,
                                   bool quiet, dct_identify_report *id, char *err, size_t err_size)
{
    const dct_effect_info *e = dct_effect_find(dg->effect);
    if (!e) return DCT_OK;
    dct_problem *p = def->problem;
    dct_effects saved = p->effects;
    dct_recal_effects(&saved, dg, &p->effects); // the problem's effects stay, as in the diagnosis
    dct_model *joint = dct_model_create(p, err, err_size);
    dct_status st = joint ? DCT_OK : DCT_ERR_VALUE;
    if (st == DCT_OK) {
        if (!quiet) cli_error("recalibrate: identifying the friction state again with %s in the plant\n", e->name);
        st = dct_identify(joint, shifts, n, def, id, err, err_size);
    }
    dct_model_destroy(joint);
    p->effects = saved;
    return st;
}

/// The identification and the diagnosis at the identified stage (sidecars without a stage get
/// it; a sidecar's own stage is kept, as in dctcal diagnose).
static int estimate(const dct_model *model, dct_measured **shifts, size_t n, const dct_diag_def *def, bool quiet,
                    dct_identify_report *id, dct_diag_report *dg)
{
    char err[1024];
    if (!quiet) cli_error("recalibrate: identifying the friction state of %zu shift%s\n", n, n == 1 ? "" : "s");
    dct_status st = dct_identify(model, shifts, n, def, id, err, sizeof err);
    size_t missing = 0;
    for (size_t i = 0; st == DCT_OK && i < n; ++i) {
        if (shifts[i]->stage) continue;
        ++missing;
        shifts[i]->stage = strdup(id->stage);
        if (!shifts[i]->stage) st = DCT_ERR_NOMEM;
    }
    if (st == DCT_OK) {
        if (!quiet)
            cli_error("recalibrate: life %.0f km (stage %s); diagnosing the effect at that stage\n", id->life_km,
                      id->stage);
        st = dct_diagnose(model, shifts, n, def, dg, err, sizeof err);
    }
    if (st == DCT_OK && missing)
        snprintf(dg->stage_source, sizeof dg->stage_source, "%s",
                 missing == n ? "identified" : "sidecars and identified");
    if (st == DCT_OK) st = identify_jointly(def, shifts, n, dg, quiet, id, err, sizeof err);
    if (st != DCT_OK) {
        cli_error("dctcal recalibrate: %s\n", st == DCT_ERR_NOMEM ? "out of memory" : err);
        return st == DCT_ERR_VALUE ? DCT_EXIT_INPUT : DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

/// DIR/problem.yaml, DIR/nominal/problem.yaml and the two reports (DIR/identify, DIR/diagnosis).
static int write_inputs(const char *out, const dct_problem *problem, const char *problem_path, const dct_model *model,
                        dct_measured *const *shifts, size_t n, const dct_diag_def *def, const dct_recal_vehicle *v)
{
    char path[DCT_PATH_MAX], err[1024];
    const char *sub[3] = {"nominal", "identify", "diagnosis"};
    for (int i = 0; i < 3; ++i) {
        if (!dct_path_fits(dct_path_join(path, sizeof path, out, sub[i])) || dct_mkdirs(path) != DCT_OK) {
            cli_error("dctcal recalibrate: cannot create %s/%s\n", cli_path_shown(out), sub[i]);
            return DCT_EXIT_FAILURE;
        }
    }
    dct_status st = DCT_OK;
    for (int corrected = 1; corrected >= 0 && st == DCT_OK; --corrected) {
        snprintf(path, sizeof path, "%s/%sproblem.yaml", out, corrected ? "" : "nominal/");
        st = dct_recal_write_problem(problem, problem_path, v, corrected, path, err, sizeof err);
    }
    if (st == DCT_OK) {
        snprintf(path, sizeof path, "%s/identify", out);
        st = dct_identify_write(model, shifts, n, def, v->identify, path, err, sizeof err);
    }
    if (st == DCT_OK) {
        snprintf(path, sizeof path, "%s/diagnosis", out);
        st = dct_diag_write(model, shifts, n, def, v->diagnosis, path, err, sizeof err);
    }
    if (st != DCT_OK) {
        cli_error("dctcal recalibrate: %s\n", err);
        return DCT_EXIT_FAILURE;
    }
    return DCT_EXIT_OK;
}

/// Both calibrations, then each one's entry at the vehicle's row on both models.
/// The entries' operating torque on the vehicle's problem file (dct_recal_entry_torque).
static int entry_torque(const char *vehicle_path, dct_recal_vehicle *v)
{
    dct_problem *p = NULL;
    dct_model *m = NULL;
    int rc = cli_load_problem(vehicle_path, &p, &m);
    char msg[512];
    if (rc == DCT_EXIT_OK && dct_recal_entry_torque(p, m, v, &v->entry_torque_nm, msg, sizeof msg) != DCT_OK) {
        cli_error("dctcal recalibrate: the vehicle's operating point: %s\n", msg);
        rc = DCT_EXIT_INPUT;
    }
    dct_model_destroy(m);
    dct_problem_free(p);
    return rc;
}

/// *finished: how many of the two calibrations (the vehicle's first) ran to the end.
static int calibrate_both(const cli_args *a, const char *out, dct_recal_vehicle *v, entry *nominal, entry *recal,
                          dct_recal_curves *curves, int *finished)
{
    char vehicle_path[DCT_PATH_MAX], nominal_path[DCT_PATH_MAX], nominal_dir[DCT_PATH_MAX];
    snprintf(vehicle_path, sizeof vehicle_path, "%s/problem.yaml", out);
    snprintf(nominal_dir, sizeof nominal_dir, "%s/nominal", out);
    snprintf(nominal_path, sizeof nominal_path, "%s/nominal/problem.yaml", out);
    bool quiet = cli_flag(a, "quiet");
    if (!quiet) cli_error("recalibrate: calibrating the vehicle's problem (%s)\n", vehicle_path);
    int rc = run_calibrate(a, vehicle_path, out);
    *finished = rc == DCT_EXIT_OK;
    if (rc == DCT_EXIT_OK && !quiet)
        cli_error("recalibrate: calibrating the nominal plant at the same axes (%s)\n", nominal_path);
    if (rc == DCT_EXIT_OK) rc = run_calibrate(a, nominal_path, nominal_dir);
    if (rc == DCT_EXIT_OK) *finished = 2;
    if (rc == DCT_EXIT_OK) rc = entry_torque(vehicle_path, v);
    if (rc == DCT_EXIT_OK && !read_entries(out, nominal_dir, v, nominal, recal, curves)) rc = DCT_EXIT_FAILURE;
    entry both[2];
    if (rc == DCT_EXIT_OK) {
        both[0] = *nominal;
        both[1] = *recal;
        rc = evaluate_on(vehicle_path, v->entry_torque_nm, v->life_km, both, 2, true);
    }
    if (rc == DCT_EXIT_OK) rc = evaluate_on(nominal_path, v->entry_torque_nm, v->life_km, both, 2, false);
    if (rc == DCT_EXIT_OK) {
        *nominal = both[0];
        *recal = both[1];
    }
    return rc;
}

int cmd_recalibrate(const cli_args *a)
{
    if (dct_launched_by_mpi()) {
        // Each rank would run the whole command and both calibrations would start MPI again.
        cli_error("dctcal recalibrate: runs in one process (its calibrations on threads): start it without "
                  "mpirun (docs/recalibrate.md)\n");
        return DCT_EXIT_USAGE;
    }
    const char *out = cli_get(a, "out");
    if (!cli_out_dir_ok("recalibrate", out)) return DCT_EXIT_USAGE;
    dct_diag_def def;
    if (!cli_fit_options(a, &def)) return DCT_EXIT_USAGE;
    size_t n = (size_t)a->positional_count - 1;
    const char *const *paths = a->positional + 1;
    if (!cli_measured_distinct("recalibrate", paths, n)) return DCT_EXIT_USAGE;
    bool quiet = cli_flag(a, "quiet"), tables = !cli_flag(a, "problem-only");
    cli_fit_progress progress;
    if (!quiet) cli_fit_progress_on(&def, &progress, "recalibrate");
    // The problem is read more than once (its text is edited into DIR/problem.yaml): a pipe or a
    // FIFO would read empty the second time.
    struct stat pst;
    if (stat(a->positional[0], &pst) == 0 && !S_ISREG(pst.st_mode)) {
        cli_error("dctcal recalibrate: %s: not a regular file: expected the problem file itself (recalibrate copies "
                  "its text into DIR/problem.yaml, so it reads it more than once; a pipe reads empty the second "
                  "time)\n",
                  a->positional[0]);
        return DCT_EXIT_USAGE;
    }
    // Checked with --problem-only too: a bad --set or --method is a usage error whatever runs.
    int checked = check_search_options(a, a->positional[0], out);
    if (checked != DCT_EXIT_OK) return checked;
    dct_problem *problem = NULL;
    dct_model *model = NULL;
    int rc = cli_load_problem(a->positional[0], &problem, &model);
    if (rc != DCT_EXIT_OK) return rc;
    dct_measured **shifts = NULL;
    rc = cli_measured_load("recalibrate", model, paths, n, quiet, &shifts);
    // What it writes file by file, with the writers' own lists (the calibrations' sets are
    // checked when they commit).
    static const char *const problems[] = {"problem.yaml", "nominal/problem.yaml", NULL};
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("recalibrate", out, NULL, problems);
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("recalibrate", out, "identify", dct_identify_result_names);
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("recalibrate", out, "diagnosis", dct_diag_result_names);
    if (rc == DCT_EXIT_OK) rc = cli_results_clear_of_inputs("recalibrate", out, NULL, dct_recal_result_names);
    // The two calibrations (DIR and DIR/nominal) commit their sets after minutes of work: a
    // clash found there would lose the fit, so it is found now.
    for (int nominal = 0; tables && nominal < 2 && rc == DCT_EXIT_OK; ++nominal) {
        const char *sub = nominal ? "nominal" : NULL;
        rc = cli_results_clear_of_inputs("recalibrate", out, sub, cli_calibrate_result_names);
        for (unsigned f = 0; f < problem->friction_count && rc == DCT_EXIT_OK; ++f) {
            for (unsigned k = 0; k < problem->frictions[f].stage_count && rc == DCT_EXIT_OK; ++k) {
                char pareto[DCT_NAME_MAX + 16];
                snprintf(pareto, sizeof pareto, "pareto_%s.png", problem->frictions[f].stages[k].name);
                const char *one[] = {pareto, NULL};
                rc = cli_results_clear_of_inputs("recalibrate", out, sub, one);
            }
        }
    }
    // An --out that cannot be made fails now, not after minutes of fitting; what the probe made is
    // removed again, so an interrupted fit leaves no empty DIR (the files come after it)
    char err[1024], created[DCT_PATH_MAX] = "";
    if (rc == DCT_EXIT_OK && dct_mkdirs_noting(out, created, sizeof created) != DCT_OK) {
        cli_error("dctcal recalibrate: --out '%s': cannot create the folder\n", cli_path_shown(out));
        rc = DCT_EXIT_FAILURE;
    }
    if (created[0]) (void)dct_remove_tree(created);
    created[0] = '\0';
    def.problem = problem;
    dct_identify_report *id = calloc(1, sizeof *id);
    dct_diag_report *dg = calloc(1, sizeof *dg);
    if (rc == DCT_EXIT_OK && (!id || !dg)) rc = DCT_EXIT_FAILURE;
    // The controller first: it reads the logs only (seconds), so its faults come before the fit.
    dct_controller_id *ctl = rc == DCT_EXIT_OK ? calloc(1, sizeof *ctl) : NULL;
    if (rc == DCT_EXIT_OK && !ctl) rc = DCT_EXIT_FAILURE;
    if (rc == DCT_EXIT_OK && dct_controller_identify(model, shifts, n, ctl, err, sizeof err) != DCT_OK) {
        cli_error("dctcal recalibrate: the vehicle's controller: %s\n", err);
        rc = DCT_EXIT_INPUT;
    }
    if (rc == DCT_EXIT_OK) rc = estimate(model, shifts, n, &def, quiet, id, dg);
    dct_recal_vehicle v;
    if (rc == DCT_EXIT_OK && dct_recal_vehicle_make(model, shifts, n, id, dg, &v, err, sizeof err) != DCT_OK) {
        cli_error("dctcal recalibrate: %s\n", err);
        rc = DCT_EXIT_INPUT;
    }
    if (rc == DCT_EXIT_OK) {
        v.controller = ctl;
        if (!quiet && !ctl->open_loop)
            cli_error("recalibrate: the logged commands are not an open-loop controller (%s): the problem's own "
                      "controller is kept\n",
                      ctl->reason);
    }
    if (rc == DCT_EXIT_OK && dct_mkdirs_noting(out, created, sizeof created) != DCT_OK) {
        cli_error("dctcal recalibrate: --out '%s': cannot create the folder\n", cli_path_shown(out));
        rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK) rc = write_inputs(out, problem, a->positional[0], model, shifts, n, &def, &v);
    bool fitted = rc == DCT_EXIT_OK; // from here on a failure keeps the fit's files: minutes of work
    entry nominal, recal;
    memset(&nominal, 0, sizeof nominal);
    memset(&recal, 0, sizeof recal);
    static dct_recal_curves curves;
    dct_calib_search_bounds(problem, curves.lower, curves.upper);
    int finished = 0;
    if (rc == DCT_EXIT_OK && tables) rc = calibrate_both(a, out, &v, &nominal, &recal, &curves, &finished);
    if (rc == DCT_EXIT_OK &&
        dct_recal_write_report(&v, tables ? &nominal : NULL, tables ? &recal : NULL, tables ? &curves : NULL,
                               a->positional[0], out, err, sizeof err) != DCT_OK) {
        cli_error("dctcal recalibrate: %s\n", err);
        rc = DCT_EXIT_FAILURE;
    }
    if (rc == DCT_EXIT_OK && !dg->holdout)
        cli_say("warning: one shift only: the diagnosis could hold no shift out (see %s/recalibration.md)\n",
                cli_path_shown(out));
    if (rc == DCT_EXIT_OK && !quiet && !tables) {
        cli_say("vehicle: life %.0f km (stage %s), effect %s\nwrote %s/problem.yaml, %s/nominal/problem.yaml and "
                "%s/recalibration.md (no tables: --problem-only)\n",
                v.life_km, id->stage, dg->effect, cli_path_shown(out), cli_path_shown(out), cli_path_shown(out));
    } else if (rc == DCT_EXIT_OK && !quiet) {
        char at[64];
        snprintf(at, sizeof at, "%.0f N m%s", v.entry_torque_nm,
                 isfinite(v.input_torque_nm) ? "" : " (no torque column: the model's at the shift's throttle)");
        cli_say("vehicle: life %.0f km (stage %s), effect %s; entry at %s: nominal %.2f bar/s, %.2f bar "
                "(cost %.4f on the vehicle's model) -> recalibrated %.2f bar/s, %.2f bar (cost %.4f)\n"
                "wrote %s/problem.yaml, %s/calibration.{csv,json,dcm,cdfx} and %s/recalibration.md\n",
                v.life_km, id->stage, dg->effect, at, nominal.x[0], nominal.x[1], nominal.on_vehicle.cost, recal.x[0],
                recal.x[1], recal.on_vehicle.cost, cli_path_shown(out), cli_path_shown(out), cli_path_shown(out));
    }
    if (rc != DCT_EXIT_OK && fitted) {
        cli_error("dctcal recalibrate: the vehicle's fit is kept in %s (problem.yaml, nominal/problem.yaml, identify/, "
                  "diagnosis/); recalibration.md was not written\n",
                  cli_path_shown(out));
        // each calibration's store keeps its finished evaluations (docs/recalibrate.md): the
        // commands, with this run's search options, finish the ones that did not end
        if (tables && finished < 2) {
            char problem_path[DCT_PATH_MAX + 16], dir[DCT_PATH_MAX];
            cli_error("dctcal recalibrate: the tables alone, without the fit again:\n");
            for (int k = finished; k < 2; ++k) {
                snprintf(dir, sizeof dir, "%s%s", out, k == 0 ? "" : "/nominal");
                snprintf(problem_path, sizeof problem_path, "%s/problem.yaml", dir);
                say_resume_command(a, problem_path, dir);
            }
        }
    } else if (rc != DCT_EXIT_OK && created[0]) {
        (void)dct_remove_tree(created); // a new DIR is not left half made
    }
    free(ctl);
    free(id);
    free(dg);
    cli_measured_free(shifts, n);
    dct_model_destroy(model);
    dct_problem_free(problem);
    return rc;
}
