// SPDX-License-Identifier: MIT
/// Life-stage calibration (docs/calibration.md): the simulator as the search's objective,
/// and the batch that searches every life stage and life point in parallel.
///
/// Cost of a shift: sum over the four metrics of weight * metric / reference
/// (problem calibration.weights and .reference). Limits (g <= 0 feasible):
/// g0 = friction loss - max_friction_loss_J, g1 = shift time - max_shift_time_s. A
/// shift that never synchronises gets shift time = shift.max_shift_time_s (so it is
/// infeasible, never silently clipped); a simulation that fails is a failed evaluation
/// with its reason (the search gives it calibration.failure_penalty).
#ifndef DCTCAL_CALIBRATE_H
#define DCTCAL_CALIBRATE_H

#include <signal.h>
#include <stdbool.h>
#include <stddef.h>

#include "dctcal/evalstore.h"
#include "dctcal/model.h"
#include "dctcal/search.h"
#include "dctcal/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Longest point key (dct_calib_point.key) and label, terminator included.
#define DCT_CALIB_KEY_MAX 96

/// One point of the life axis to calibrate: a named stage or a position in km.
typedef struct dct_calib_point {
    char label[DCT_CALIB_KEY_MAX]; ///< what the user reads: "early", "life_150000km", "life_75000.2km"
    char key[DCT_CALIB_KEY_MAX];   ///< the store key, unique by construction: "stage:early", "life:75000.2"
                                   ///< (kind + exact value: the shortest decimal that reads back bit-exact)
    char stage[64];                ///< stage name ("" for a life position)
    double life_km;                ///< life position; NAN for a stage
    /// The input-torque level (calibration maps): false = the problem's own shift throttle with
    /// the section's references and limits (what the point constructors below give).
    bool has_level;
    unsigned level;                      ///< index of the level in calibration.torque_levels
    double input_torque_nm;              ///< engine torque at the shift command, N m
    double throttle;                     ///< the throttle that gives it
    dct_calibration_reference reference; ///< the level's cost references
    dct_calibration_limits limits;       ///< the level's limits
    double reserve_pressure_bar;         ///< lowest max pressure of the torque-capacity reserve; NAN = none
} dct_calib_point;

/// Objective context for one point at one fidelity. The model is borrowed.
typedef struct dct_calib_objective {
    const dct_problem *problem; ///< borrowed: the calibration settings and control ranges
    const dct_model *model;
    dct_calib_point point;
    dct_fidelity fidelity;
    double eval_wall_limit_s; ///< per-evaluation wall-time limit (0 = none)
} dct_calib_objective;

/// The objective callback (dct_objective_fn): simulates x = (rise rate, max pressure).
dct_status dct_calib_evaluate(void *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out);

/// The four weighted cost terms of an evaluation (for the tables' breakdown), with the
/// section's references.
void dct_calib_cost_terms(const dct_problem *p, const dct_eval *e, double terms[4]);
/// The same with the point's references (its torque level's when it has one).
void dct_calib_cost_terms_at(const dct_problem *p, const dct_calib_point *pt, const dct_eval *e, double terms[4]);

/// The search box, x = (rise rate bar/s, max pressure bar): the problem's
/// shift.rise_rate_bar_per_s and shift.max_pressure_bar [min, max] (the shift must exist).
void dct_calib_search_bounds(const dct_problem *p, double lower[DCT_SEARCH_DIM], double upper[DCT_SEARCH_DIM]);

/// Search problem for an objective: bounds from shift.rise_rate_bar_per_s and
/// .max_pressure_bar, constraint scales from the limits, failure cost from the penalty.
/// problem_key and label are borrowed (store keys).
void dct_calib_search_problem(dct_calib_objective *obj, const char *problem_key, const char *label,
                              dct_search_problem *out);

/// Search settings from the calibration section for `method` (NULL = the section's
/// method) at the search `fidelity`: budget, time limit, seed, dense grid, the paper's 3x3
/// levels for "grid:levels", the cost's noise (the section's, else the fidelity's own).
dct_status dct_calib_search_def(const dct_problem *p, const char *method, dct_fidelity fidelity, dct_search_def *out,
                                char *msg, size_t msg_size);

/// Relative cost noise of repeated simulations at a fidelity, three times the measured
/// standard deviation of a gain (results/bench_calibrate.md, "Cost noise"): 2.3e-5 fast,
/// 1.6e-4 full.
double dct_calib_cost_noise_rel(dct_fidelity fidelity);

/// A named stage point (stage: a name of at most 63 bytes).
void dct_calib_stage_point(const char *stage, dct_calib_point *out);
/// A life-position point; life_km must be finite.
void dct_calib_life_point(double life_km, dct_calib_point *out);

/// Every stage point of the on-coming clutch's friction followed by every life point of the
/// calibration section, in a malloc'ed array (*points, caller frees with free()). No cap:
/// the problem loader bounds both lists (docs/problem-format.md). DCT_ERR_NOMEM.
dct_status dct_calib_points(const dct_problem *p, dct_calib_point **points, size_t *count);

/// Refuses a point list whose rows would be ambiguous in the calibration tables or the
/// store: a stage name that is not [A-Za-z0-9_]+ (it becomes part of DCM/CDFX names), the
/// name "Life" (the life curves are <prefix>_<quantity>_Life), a stage named like a life
/// point's label ("life_75000km"), or two life points that print alike at
/// DCT_TABLES_SIGNIFICANT_DIGITS. DCT_ERR_VALUE with "FILE: key 'K': value 'V': expected ..."
/// in msg (file = the problem file's path, for the message).
dct_status dct_calib_points_check(const dct_problem *p, const char *file, const dct_calib_point *points, size_t count,
                                  char *msg, size_t msg_size);

/// Most tasks one task is warm-started from (dct_calib_task.warm_from).
#define DCT_CALIB_WARM_MAX 4

/// One task of a batch and its outcome.
typedef struct dct_calib_task {
    dct_calib_point point;
    const dct_model *model; ///< borrowed: the model at the point's torque level; NULL = the batch's
    const char *method;     ///< NULL = the batch's method (borrowed)
    dct_status status;      ///< DCT_OK when the search ran
    char message[256];
    dct_search_result search; ///< at the search fidelity (owns its trials)
    dct_eval full;            ///< the search's best point re-simulated at full fidelity
    bool have_full;
    bool done;
    /// -1, or the index of the task whose search this one shares: the same friction at
    /// every clutch and the same method pose the same search, which runs once.
    int same_as;
    /// Tasks that must finish before this one starts and whose results seed its search
    /// (warm start). Fixed by the points alone (dct_calib_graph), never by timing or ranks.
    size_t warm_from[DCT_CALIB_WARM_MAX];
    unsigned warm_from_count;
} dct_calib_task;

/// Progress of a running batch (for the progress bar).
typedef struct dct_calib_progress {
    size_t tasks_done, task_count;
    size_t evaluations;          ///< real evaluations so far (all threads)
    size_t expected_evaluations; ///< budget-based estimate of the total
    double elapsed_s;
} dct_calib_progress;

typedef void (*dct_calib_progress_fn)(void *user, const dct_calib_progress *progress, const dct_calib_task *finished);

/// A batch: every task searched with `method` at `fidelity`, on `threads` threads.
typedef struct dct_calib_batch {
    const dct_problem *problem; ///< borrowed: the calibration settings and control ranges
    const dct_model *model;
    const char *problem_key; ///< store key of the problem (name + content hash), borrowed
    const char *method;      ///< NULL = problem calibration.method
    dct_fidelity fidelity;
    unsigned threads;               ///< >= 1; at most 64 run at once (the command line refuses more)
    dct_evalstore *store;           ///< borrowed, may be NULL
    bool resume;                    ///< prefill each task's cache from the store
    bool verify_full;               ///< re-simulate each optimum at full fidelity
    dct_calib_progress_fn progress; ///< may be NULL; called from the calling thread
    void *progress_user;
    volatile sig_atomic_t *interrupt; ///< may be NULL; non-zero stops every task before its next evaluation
    const char *const *settings;      ///< "NAME=VALUE" search parameters (docs/search.md §5) for every task, borrowed
    size_t setting_count;
    /// The step the tables store per variable (rise rate, maximum pressure: the label map's
    /// resolution), which the map smoothing reads directions at; 0 = none.
    double stored_step[2];
} dct_calib_batch;

/// Applies "NAME=VALUE" search parameters to def, in order (dct_search_def_set). On error
/// msg names the setting and the reason.
dct_status dct_calib_apply_settings(dct_search_def *def, const char *const *settings, size_t count, char *msg,
                                    size_t msg_size);

/// Runs all tasks (no cap on their number). Returns DCT_OK when every task ran,
/// DCT_ERR_TIMEOUT when interrupted (finished evaluations are in the store), DCT_ERR_IO as
/// soon as a store write fails (no new task starts, running ones stop at their next
/// evaluation: a result the store cannot keep is not worth computing), or the first task's
/// failure status.
dct_status dct_calib_run_batch(const dct_calib_batch *batch, dct_calib_task *tasks, size_t task_count, char *msg,
                               size_t msg_size);

/// Called after each real evaluation of a task (progress counters); user is the caller's.
typedef void (*dct_calib_eval_fn)(void *user);

/// The schedule of a batch, the same for threads and MPI ranks: sets every task's same_as
/// (the first task of equal friction and method runs the search), resets the outcomes, and
/// writes into order[0 .. *run_count) the tasks that search, most expensive first.
/// order has task_count entries. DCT_ERR_NOMEM.
dct_status dct_calib_plan(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, size_t *order,
                          size_t *run_count);

/// Runs task k (its search through b->store, then the full-fidelity re-check): the one
/// execution of a task that the thread batch and an MPI worker share. Reads only the results
/// of tasks[k].warm_from. Sets tasks[k].status and .message; on_eval (may be NULL) is called
/// after each real evaluation. Returns DCT_ERR_IO when a store write failed (the batch must
/// start no new task), else DCT_OK whatever the task's own status.
dct_status dct_calib_run_task(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, size_t k,
                              dct_calib_eval_fn on_eval, void *user);

/// Hands task k's outcome to every task whose same_as is k (deep copies).
void dct_calib_share_result(dct_calib_task *tasks, size_t task_count, size_t k);

/// The batch's dependency graph (docs/calibration.md, "Warm starts"), after the same_as
/// sharing: fills every task's warm_from from the points alone (torque level, life position,
/// sharing) and whether warm starts are on (calibration.warm_start, a "warm_start" setting).
/// Only tasks that run a search get edges, and only to tasks that run one; the graph is
/// acyclic: an edge goes from the anchor level outwards one level at a time, and within a
/// level from the coarse wave (every DCT_CALIB_GRAPH_STRIDE-th entry along life, the last
/// included) to the entries between.
void dct_calib_graph(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count);

/// Spacing of the graph's coarse wave along a level's life axis, in searches.
#define DCT_CALIB_GRAPH_STRIDE 4

/// Frees what the tasks own (their search results).
void dct_calib_tasks_clear(dct_calib_task *tasks, size_t task_count);

/// One input-torque level of the maps, resolved: the throttle that gives the torque and the
/// model at that throttle (owned).
typedef struct dct_calib_level {
    double input_torque_nm;
    double throttle;
    dct_calibration_reference reference;
    dct_calibration_limits limits;
    dct_model *model;
} dct_calib_level;

/// The problem's torque levels (calibration.torque_levels; none = one level at the shift's
/// own throttle), each with its throttle and model. DCT_ERR_VALUE with a FILE:LINE message
/// when the engine cannot give a level's torque at the upshift.
dct_status dct_calib_levels_make(const dct_problem *p, const dct_model *model, dct_calib_level **levels, size_t *count,
                                 char *msg, size_t msg_size);
void dct_calib_levels_free(dct_calib_level *levels, size_t count);

/// The point `base` at torque level `index`: the level's references, limits and reserve
/// pressure; with a torque axis in the file its key and label name the torque.
void dct_calib_point_at_level(const dct_problem *p, const dct_calib_point *base, unsigned index,
                              const dct_calib_level *level, dct_calib_point *out);

/// Lowest maximum pressure whose on-coming clutch capacity, mu at lock-up of the point's
/// friction, is factor x input_torque_nm (bar); NAN without an on-coming clutch.
double dct_calib_reserve_pressure(const dct_problem *p, const dct_model *m, const dct_calib_point *pt,
                                  double input_torque_nm, double factor);
/// On-coming clutch capacity at a pressure, N m (mu at lock-up of the point's friction).
double dct_calib_capacity_nm(const dct_problem *p, const dct_model *m, const dct_calib_point *pt, double pressure_bar);

/// One life entry of a smoothed map.
typedef struct dct_calib_map_entry {
    dct_eval chosen;   ///< the table's calibration there (a simulated one)
    dct_eval best;     ///< the best evaluation any search found there
    size_t candidates; ///< calibrations simulated there that the smoothing chose from
    unsigned breaches; ///< rules the entry's curve still breaks (its level, 0 when smooth)
    dct_eval *evals;   ///< stage entries: every calibration simulated there (owned), for the Pareto view
    size_t eval_count;
} dct_calib_map_entry;

/// Frees what map entries own (their evaluations).
void dct_calib_map_entries_clear(dct_calib_map_entry *entries, size_t count);

/// After dct_calib_run_batch: re-simulates each life entry's neighbours' optima at the
/// entry, and each search's optimum at its lowest maximum pressure (store label "<key>@<fidelity>#recheck", so --resume recomputes nothing), then
/// chooses each level's life curve by dct_smooth_path (docs/calibration.md). life[l * n_life
/// + i] is the task index of level l's i-th life point (life increasing); out has levels x
/// n_life entries; *rechecks receives the number of re-simulations. DCT_ERR_IO (store),
/// DCT_ERR_TIMEOUT (interrupted), DCT_ERR_NOMEM.
/// stages[l * n_stage + s] is the task of level l's stage s; stage_out (levels x n_stage)
/// receives each stage row's choice among its search's evaluations (the same tie rule).
dct_status dct_calib_smooth_maps(const dct_calib_batch *b, const dct_calib_task *tasks, const size_t *life,
                                 size_t levels, size_t n_life, const size_t *stages, size_t n_stage,
                                 dct_calib_map_entry *out, dct_calib_map_entry *stage_out, size_t *rechecks, char *msg,
                                 size_t msg_size);

/// Tie rule of the smoothing (dct_smooth_rules.tie_weight): 1e-4 in cost units per full range
/// of the maximum pressure, ten times the relative cost noise of repeated simulations (1e-5,
/// results/fidelity.md) at a typical cost of 0.5.
#define DCT_CALIB_TIE_WEIGHT 1e-4

/// FNV-1a 64-bit hash of len bytes (a loaded problem's source_bytes), as 16 hex digits in out[17].
void dct_calib_bytes_hash(const unsigned char *bytes, size_t len, char out[17]);
/// The same hash of a file's bytes; DCT_ERR_IO if unreadable.
dct_status dct_calib_file_hash(const char *path, char out[17]);

#ifdef __cplusplus
}
#endif

#endif
