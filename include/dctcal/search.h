// SPDX-License-Identifier: MIT
/// Search of the two calibration variables of one clutch life stage (docs/search.md).
///
/// The module never sees the simulator: it calls a `dct_objective_fn` for a point
/// x = (x0, x1) inside the bounds of a `dct_search_problem` (for the DCT x0 = rise rate
/// [bar/s], x1 = max pressure [bar]) and receives a `dct_eval` record. Methods are
/// plug-ins in a registry with a name table (`dct_search_method_count/_at/_find`):
///
///   "grid"          dense N x M uniform grid over the bounds (default 25 x 25)
///   "grid:levels"   the paper's 3 x 3 levels (two arrays of values, up to 16 each)
///   "nlopt"         GN_DIRECT_L global stage, then an LN_COBYLA polish with the two limits
///   "nlopt:<NAME>"  any NLopt algorithm by its nlopt_algorithm_from_string name
///   "ipopt"         interior-point NLP on the surrogate smooth_cost, g <= 0, central differences
///
/// Every method runs through the same evaluation path: an exact-bits cache, an optional
/// persistent store (dctcal/evalstore.h), one evaluation budget and wall-time limit
/// (`dct_search_stop`), best-feasible tracking and the full list of evaluated points.
#ifndef DCTCAL_SEARCH_H
#define DCTCAL_SEARCH_H

#include <signal.h>
#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Number of decision variables (rise rate, max pressure).
#define DCT_SEARCH_DIM 2
/// Number of inequality limits g_i <= 0 (friction loss, shift time).
#define DCT_SEARCH_CONSTRAINTS 2
/// Size of the failure-reason buffer of a `dct_eval`, terminating NUL included.
#define DCT_EVAL_REASON_MAX 160
/// Most values per axis of the "grid:levels" method.
#define DCT_SEARCH_MAX_LEVELS 16
/// Size of the fixed text buffers (method name, NLopt algorithm names, status text).
#define DCT_SEARCH_NAME_MAX 64
#define DCT_SEARCH_TEXT_MAX 256

/// Persistent evaluation store (dctcal/evalstore.h); opaque here.
typedef struct dct_evalstore dct_evalstore;

/// One evaluation of the objective at x. The evaluator fills the metrics, cost,
/// smooth_cost and g (and may write `reason`); the search module owns x, feasible,
/// status and wall_s. A failed evaluation (status != DCT_OK, or a non-finite cost,
/// smooth_cost or g from the evaluator) is recorded with
/// cost = smooth_cost = problem->failure_cost, g_i = +problem->constraint_scale_i,
/// feasible = false; the metric values the evaluator wrote are kept for diagnosis.
typedef struct dct_eval {
    double x[DCT_SEARCH_DIM];         ///< evaluated point, physical units (bar/s, bar for the DCT)
    double hub_speed_std_rpm;         ///< detrended std of the on-coming hub speed (NAN if not set)
    unsigned stick_slip_count;        ///< stick-slip episodes (integer count)
    double friction_loss_j;           ///< friction loss of both clutches [J] (NAN if not set)
    double shift_time_s;              ///< shift time [s] (NAN if not set)
    double cost;                      ///< true cost (with the integer stick-slip count)
    double smooth_cost;               ///< surrogate from the evaluator (soft count), used by Ipopt
    double g[DCT_SEARCH_CONSTRAINTS]; ///< limits, evaluator units, <= 0 feasible (e.g. loss - max_loss)
    bool feasible;                    ///< status == DCT_OK and every g_i <= 0 (strict, no tolerance)
    dct_status status;                ///< DCT_OK or the evaluator's failure status
    double wall_s;                    ///< wall time of the evaluator call [s]
    char reason[DCT_EVAL_REASON_MAX]; ///< failure reason ("" when status == DCT_OK)
} dct_eval;

/// Objective callback. `ctx` is the problem's borrowed context, x is inside the
/// bounds, `out` comes pre-filled (x set, metrics NAN, cost NAN, reason "") and must be
/// filled with metrics, cost, smooth_cost and g. Return DCT_OK, or a failure status
/// (e.g. DCT_ERR_SOLVER, DCT_ERR_NOT_SYNCED) with an optional text in out->reason;
/// a failure is a value, never a crash: the point gets the penalty of `dct_eval`.
/// Called from the thread that runs the search; one run calls it sequentially.
typedef dct_status (*dct_objective_fn)(void *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out);

/// What to search: the evaluator and its box. Fill with dct_search_problem_default().
typedef struct dct_search_problem {
    const char *name;             ///< problem name (store key), borrowed; no '|' or control characters
    const char *stage;            ///< life-stage / life-point label (store key), borrowed; same rule
    double lower[DCT_SEARCH_DIM]; ///< finite, lower < upper, physical units
    double upper[DCT_SEARCH_DIM];
    dct_objective_fn objective;                      ///< required
    void *ctx;                                       ///< borrowed, passed to objective
    double constraint_scale[DCT_SEARCH_CONSTRAINTS]; ///< > 0; g_i / scale_i is the dimensionless
        ///< violation used by penalties (use the limit, e.g. max_loss_j). Default 1
    double failure_cost;                    ///< cost of a failed evaluation; must exceed every real cost. Default 1e3
    const volatile sig_atomic_t *interrupt; ///< borrowed, may be NULL: when non-zero the run stops before
                                            ///< its next real evaluation (stop reason "interrupted"). Default NULL
    /// Warm start (def->warm_start, method "nlopt"): optima of neighbouring searches (their x is
    /// read, clamped into this box), borrowed, may be NULL. Default NULL, 0
    const dct_eval *seeds;
    size_t seed_count;
} dct_search_problem;

/// Default problem: name "problem", stage "stage", box [0,1]^2, no objective,
/// constraint_scale {1, 1}, failure_cost 1e3.
dct_search_problem dct_search_problem_default(void);

/// Shared stopping criteria of every method (one struct, NLopt style).
typedef struct dct_search_stop {
    unsigned max_evals; ///< real evaluations (cache hits are free); >= 1. Default 500
    double max_wall_s;  ///< wall-time limit of one run [s]; > 0. Default 1800
    double xtol_abs;    ///< step tolerance in normalised [0,1] units (NLopt xtol_abs). Default 1e-4
    double ftol_rel;    ///< relative cost tolerance (NLopt ftol_rel); 0 = off. Default 1e-10
    double ftol_abs;    ///< absolute cost tolerance (NLopt ftol_abs); 0 = off. Default 0
    unsigned max_iter;  ///< Ipopt iterations per solve (each multi-start solve). Default 200
} dct_search_stop;

/// Values of one axis of "grid:levels" (physical units, inside the bounds).
typedef struct dct_search_levels {
    unsigned count; ///< 0 = three levels at 1/6, 1/2, 5/6 of the range
    double value[DCT_SEARCH_MAX_LEVELS];
} dct_search_levels;

/// How to search. Fill with dct_search_def_default(), then set fields directly or by
/// name with dct_search_def_set(). Self-contained (no borrowed pointers).
typedef struct dct_search_def {
    char method[DCT_SEARCH_NAME_MAX]; ///< registry name, e.g. "nlopt:LN_BOBYQA". Default "nlopt"
    dct_search_stop stop;
    unsigned long seed; ///< passed to nlopt_srand before every NLopt run. Default 20200417
    // grid
    unsigned grid_n, grid_m;     ///< dense grid points along x0 and x1, >= 2. Default 25, 25
    dct_search_levels levels_x0; ///< "grid:levels" values of x0
    dct_search_levels levels_x1; ///< "grid:levels" values of x1
    // nlopt
    char global_algorithm[DCT_SEARCH_NAME_MAX]; ///< "nlopt" global stage. Default "GN_DIRECT_L"
    char local_algorithm[DCT_SEARCH_NAME_MAX];  ///< "nlopt" polish stage, and the subsidiary of
                                                ///< MLSL / AUGLAG under "nlopt:<NAME>". Default "LN_COBYLA"
    unsigned global_evals;                      ///< evaluation budget of the global stage (capped at half of
                                                ///< stop.max_evals, rounded up). Default 30
    double polish_step;                         ///< initial step of the polish, normalised units. Default 0.05
    double initial_step;                        ///< initial step of a local "nlopt:<NAME>", normalised. Default 0.25
    unsigned population;                        ///< NLopt stochastic population; 0 = NLopt's default. Default 0
    double penalty_weight;                      ///< w of the penalty w (v + v^2), v = sum max(0, g_i/scale_i), for
                                                ///< global algorithms without constraint support; exact when w exceeds
                                                ///< the multiplier of the scaled limit. Default 2
    bool auglag_local;                          ///< local algorithms without constraint support (BOBYQA, SBPLX, ...)
                                                ///< minimise NLopt's augmented Lagrangian (AUGLAG, the algorithm as
                                                ///< subsidiary) instead of the fixed penalty. Default true
    // derivatives (ipopt, gradient-based NLopt algorithms)
    double fd_step; ///< central-difference step, normalised units. Default 0.03
    // ipopt
    bool ipopt_grid_start;       ///< start from the best of a 3x3 grid (true) or the centre. Default true
    double ipopt_tol;            ///< Ipopt "tol". Default 1e-7
    double ipopt_acceptable_tol; ///< Ipopt "acceptable_tol" (2 settled iterations end a solve). Default 1e-3
    unsigned ipopt_starts;       ///< solves from the best 3x3 grid points, 1..4. Default 2
    double ipopt_mu_init;        ///< initial barrier parameter (monotone strategy). Default 1e-2
    double ipopt_first_step;     ///< longest first quasi-Newton step (normalised). Default 0.1
    double ipopt_start_margin;   ///< start grid at margin, 1/2, 1 - margin (normalised). Default 0.1
    // warm starts and the noise-tied stop (docs/search.md §4.5)
    bool warm_start;            ///< "nlopt" with problem->seeds: seeds, polish, a short global safeguard. Default false
    unsigned warm_max_evals;    ///< real-evaluation budget of a warm-started run (<= stop.max_evals). Default 16
    unsigned warm_global_evals; ///< DIRECT-L share of its global safeguard (5 = DIRECT's centre and its
                                ///< four points at +-1/3 of the box). Default 5
    double warm_distinct;       ///< a safeguard point farther than this from the polished seed (normalised,
                                ///< inf-norm) is another basin, polished when better. Default 0.1
    bool noise_stop;       ///< polish ends after stall_evals requests without a gain above the noise. Default false
    double cost_noise_rel; ///< relative: a smaller gain is none. 5e-5 here; dct_calib_cost_noise_rel in a calibration
    unsigned stall_evals;  ///< requests without a gain that end the polish (2 COBYLA simplices in 2-D). Default 6
} dct_search_def;

/// The defaults listed in dct_search_def.
dct_search_def dct_search_def_default(void);

/// Type of a method parameter.
typedef enum dct_search_param_type {
    DCT_SEARCH_PARAM_UINT,  ///< unsigned
    DCT_SEARCH_PARAM_ULONG, ///< unsigned long ("seed")
    DCT_SEARCH_PARAM_DOUBLE,
    DCT_SEARCH_PARAM_BOOL,   ///< "true"/"false"/"1"/"0"
    DCT_SEARCH_PARAM_STRING, ///< NLopt algorithm name (checked) or method name
    DCT_SEARCH_PARAM_LEVELS, ///< comma-separated list of doubles
    DCT_SEARCH_PARAM_TYPE_COUNT
} dct_search_param_type;

/// One tunable parameter: its field in dct_search_def, its range and its meaning.
typedef struct dct_search_param {
    const char *name; ///< e.g. "grid_n"
    dct_search_param_type type;
    size_t offset;    ///< offsetof(dct_search_def, field)
    double min, max;  ///< valid range (numbers; count for LEVELS)
    const char *unit; ///< "" when dimensionless
    const char *doc;
} dct_search_param;

/// A method type in the registry.
typedef struct dct_search_method_info {
    const char *name;  ///< "grid", "grid:levels", "nlopt", "nlopt:", "ipopt"
    bool takes_suffix; ///< name is a prefix; the rest of the method string is an argument
    const char *summary;
    const dct_search_param *params; ///< the parameters the method reads (static storage)
    size_t param_count;
} dct_search_method_info;

/// Number of registered method types.
size_t dct_search_method_count(void);
/// Method type i (i < count), static storage.
const dct_search_method_info *dct_search_method_at(size_t i);
/// Looks up a method string ("nlopt:GN_CRS2_LM"). Returns the method type, or NULL if
/// no type matches; *suffix (may be NULL) points into `name` after the prefix ("" if none).
/// An unknown NLopt algorithm is found here and rejected by dct_search_def_validate.
const dct_search_method_info *dct_search_method_find(const char *name, const char **suffix);

/// Parameters shared by every method (stop.*, seed, method), static storage.
const dct_search_param *dct_search_common_params(size_t *count);
/// Sets a parameter by name from text (common or any method's), checking type and
/// range. DCT_ERR_REFERENCE for an unknown name, DCT_ERR_VALUE for a bad value; a
/// message naming the parameter, the value and the expectation goes to msg (may be NULL).
dct_status dct_search_def_set(dct_search_def *def, const char *name, const char *value, char *msg, size_t msg_size);
/// Formats the effective value of a parameter (for the run manifest). Returns buf.
char *dct_search_param_format(const dct_search_def *def, const dct_search_param *param, char *buf, size_t size);
/// Checks a definition against a problem: method exists (NLopt names included),
/// ranges, levels inside the bounds, problem fields valid. DCT_OK, DCT_ERR_REFERENCE
/// or DCT_ERR_VALUE with a message in msg (may be NULL).
dct_status dct_search_def_validate(const dct_search_def *def, const dct_search_problem *problem, char *msg,
                                   size_t msg_size);

/// Evaluation cache keyed by the exact bit pattern of x (x and nextafter(x) are
/// different keys; -0.0 and +0.0 too). One cache serves one (problem, stage): sharing
/// it between stages is a programmer error. Not thread-safe: one run at a time.
typedef struct dct_search_cache dct_search_cache;

/// Cache counters.
typedef struct dct_search_cache_stats {
    size_t entries;       ///< records held
    size_t evaluations;   ///< records inserted by real evaluations
    size_t preloaded;     ///< records inserted by dct_search_cache_preload (resume)
    size_t lookups, hits; ///< dct_search_cache_lookup calls and successes
} dct_search_cache_stats;

/// Creates an empty cache. NULL on no memory.
dct_search_cache *dct_search_cache_create(size_t capacity_hint);
/// Frees a cache. Accepts NULL.
void dct_search_cache_destroy(dct_search_cache *cache);
/// Copies the record of x into *out (may be NULL) and returns true if present.
bool dct_search_cache_lookup(dct_search_cache *cache, const double x[DCT_SEARCH_DIM], dct_eval *out);
/// Inserts or replaces the record e (keyed by e->x) as a real evaluation. DCT_ERR_NOMEM.
dct_status dct_search_cache_insert(dct_search_cache *cache, const dct_eval *e);
/// Inserts or replaces a record read back from a store (counted as preloaded).
dct_status dct_search_cache_preload(dct_search_cache *cache, const dct_eval *e);
/// Like dct_search_cache_lookup, and says whether the record came from a store and
/// is requested for the first time in this run (then clears that mark): a resumed run
/// counts such a request against its budget, as the interrupted run counted the real
/// evaluation, so it stops at exactly the same point.
bool dct_search_cache_take(dct_search_cache *cache, const double x[DCT_SEARCH_DIM], dct_eval *out, bool *was_preloaded);
/// Current counters.
dct_search_cache_stats dct_search_cache_get_stats(const dct_search_cache *cache);

/// Phase of a method in which a point was requested (for plots).
typedef enum dct_search_phase {
    DCT_SEARCH_PHASE_GRID,     ///< grid point
    DCT_SEARCH_PHASE_GLOBAL,   ///< NLopt global algorithm (also a lone "nlopt:<NAME>")
    DCT_SEARCH_PHASE_LOCAL,    ///< NLopt polish
    DCT_SEARCH_PHASE_START,    ///< Ipopt starting grid
    DCT_SEARCH_PHASE_NLP,      ///< Ipopt iterate / line-search trial
    DCT_SEARCH_PHASE_GRADIENT, ///< central-difference stencil point
    DCT_SEARCH_PHASE_COUNT
} dct_search_phase;

/// Static name of a phase ("grid", "global", ...).
const char *dct_search_phase_name(dct_search_phase phase);

/// One requested point of a run, in request order.
typedef struct dct_search_trial {
    dct_eval eval;
    bool cache_hit; ///< served from the cache (or the store on resume), not evaluated
    dct_search_phase phase;
} dct_search_trial;

/// Why a run ended.
typedef enum dct_search_stop_reason {
    DCT_SEARCH_STOP_METHOD,      ///< the method's own criterion (grid done, xtol, Ipopt converged...)
    DCT_SEARCH_STOP_BUDGET,      ///< stop.max_evals real evaluations used
    DCT_SEARCH_STOP_WALL_TIME,   ///< stop.max_wall_s elapsed
    DCT_SEARCH_STOP_ERROR,       ///< the method failed (NLopt/Ipopt error, no memory)
    DCT_SEARCH_STOP_INTERRUPTED, ///< problem->interrupt was raised (SIGINT/SIGTERM)
    DCT_SEARCH_STOP_REASON_COUNT
} dct_search_stop_reason;

/// Static name of a stop reason ("method", "budget", "wall_time", "error").
const char *dct_search_stop_reason_name(dct_search_stop_reason reason);

/// Result of one run. Owns `trials`: release with dct_search_result_clear().
typedef struct dct_search_result {
    char method[DCT_SEARCH_NAME_MAX]; ///< method string as run
    bool found;                       ///< at least one successful (status DCT_OK) evaluation
    bool feasible;                    ///< `best` is feasible
    dct_eval best;                    ///< best feasible point by true cost; if none is feasible, the
                                      ///< successful point of least scaled violation (feasible = false)
    dct_eval final;                   ///< the point the method itself returned (NLopt's x, the best of
        ///< Ipopt's solutions with its TRUE cost; grid: = best), evaluated through the cache
    size_t n_evals;        ///< real evaluations (objective calls) of this run
    size_t n_cache_hits;   ///< requests served by the cache
    size_t n_resumed;      ///< of those, evaluations of an interrupted run read from the store
                           ///< (they count against stop.max_evals, as they did then)
    size_t n_failed;       ///< real evaluations with status != DCT_OK
    size_t n_store_errors; ///< records the store failed to write: the first stops the run (DCT_ERR_IO)
    double wall_s;         ///< wall time of the run [s]
    dct_search_stop_reason stop_reason;
    char method_status[DCT_SEARCH_TEXT_MAX]; ///< method's own text, e.g. "GN_DIRECT_L: MAXEVAL_REACHED;
                                             ///< LN_COBYLA: XTOL_REACHED" or "Ipopt: Solve_Succeeded (12 iterations)"
    unsigned long seed;
    dct_search_trial *trials; ///< owned, n_trials entries, request order (cache hits included)
    size_t n_trials;
} dct_search_result;

/// Frees the trials of a result and zeroes it. Accepts NULL.
void dct_search_result_clear(dct_search_result *result);

/// Deep copy (dst owns its own trials). DCT_ERR_NOMEM leaves dst without trials.
dct_status dct_search_result_copy(dct_search_result *dst, const dct_search_result *src);

/// Runs def->method on problem. `cache` (borrowed, may be NULL = private cache for this
/// run) is read and filled; `store` (borrowed, may be NULL) receives every real
/// evaluation as it completes. `out` is always initialised (clear it afterwards).
/// Returns DCT_OK when the method ran (check out->found / out->feasible and
/// out->stop_reason), DCT_ERR_REFERENCE / DCT_ERR_VALUE for an invalid definition or
/// problem (nothing evaluated), DCT_ERR_NOMEM, DCT_ERR_IO when a store write failed (the
/// run stopped there; out->n_store_errors = 1). A failing evaluator never fails the run.
/// Ipopt runs are serialised process-wide (MUMPS in Ipopt 3.11 is not thread-safe);
/// other methods may run concurrently on different caches.
dct_status dct_search_run(const dct_search_problem *problem, const dct_search_def *def, dct_search_cache *cache,
                          dct_evalstore *store, dct_search_result *out);

/// Central-difference gradient check of smooth_cost at one point.
typedef struct dct_gradient_check {
    double x[DCT_SEARCH_DIM];
    double h_norm;                     ///< step used, normalised units
    double central[DCT_SEARCH_DIM];    ///< d smooth_cost / d x_i with step h (physical units of x)
    double richardson[DCT_SEARCH_DIM]; ///< (4 D(h/2) - D(h)) / 3, a finer O(h^4) estimate
    double rel_error[DCT_SEARCH_DIM];  ///< |central - richardson| / max(|richardson|_inf, 1e-12)
    double max_rel_error;
} dct_gradient_check;

/// Gradient of smooth_cost at x in physical units, by the central differences Ipopt
/// uses (step h_norm * (upper - lower) per axis; second-order one-sided within h of a
/// bound). Evaluations go through `cache` (borrowed, may be NULL). Returns DCT_OK,
/// DCT_ERR_VALUE (bad x / h / problem) or the failure status of a stencil evaluation.
dct_status dct_search_gradient(const dct_search_problem *problem, dct_search_cache *cache,
                               const double x[DCT_SEARCH_DIM], double h_norm, double grad[DCT_SEARCH_DIM]);
/// Compares the central difference at h_norm with the Richardson estimate from h_norm
/// and h_norm/2. A large max_rel_error means evaluator noise or a kink at the scale h:
/// raise fd_step or fix the surrogate. Same statuses as dct_search_gradient.
dct_status dct_search_gradient_check(const dct_search_problem *problem, dct_search_cache *cache,
                                     const double x[DCT_SEARCH_DIM], double h_norm, dct_gradient_check *out);

#ifdef __cplusplus
}
#endif

#endif
