// SPDX-License-Identifier: MIT
/// Calibration tables: the optimal calibration of one problem along the clutch's life,
/// a hygiene check, and four emitters (CSV, JSON, DCM, CDFX). Formats, names, units
/// and the hygiene rules are defined in docs/tables.md.
///
/// A dct_tables is a *view*: every pointer in it is borrowed from the caller (the
/// search), which keeps the strings and row arrays alive while a function here runs.
/// Nothing in this module allocates or keeps a pointer after it returns.
#ifndef DCTCAL_TABLES_H
#define DCTCAL_TABLES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The life axis must hold at least this many points ...
#define DCT_TABLES_MIN_LIFE_POINTS 7
/// ... start at this life, km ...
#define DCT_TABLES_LIFE_START_KM 0.0
/// ... and reach at least this life, km.
#define DCT_TABLES_LIFE_END_KM 300000.0
/// A warning is given when a curve (rise rate or max pressure vs life) changes between
/// neighbouring life points by more than this fraction of the variable's range
/// (max - min of the two rows' bounds, see docs/tables.md).
#define DCT_TABLES_JUMP_FRACTION 0.25
/// Most stages a table set takes: the problem loader's limit (64 per friction law), so a
/// calibration the loader accepts is never refused after its search.
#define DCT_TABLES_MAX_STAGES 64
/// A curve over life may change its direction at most this often (a warning beyond).
#define DCT_TABLES_MAX_REVERSALS 1
/// A change between neighbours (as stored) smaller than this fraction of the variable's range
/// is round-off, not a direction: the tables check and the map smoothing use the same.
#define DCT_TABLES_DIRECTION_TIE 1e-9
/// The table's cost against the best cost any search found: summed over a level's
/// life rows at most DCT_TABLES_SUM_COST_RATIO x, and at no entry more than
/// DCT_TABLES_ENTRY_COST_RATIO x (a warning beyond; docs/calibration.md).
#define DCT_TABLES_SUM_COST_RATIO   1.03
#define DCT_TABLES_ENTRY_COST_RATIO 1.10
/// Significant digits of every number written by the emitters (C "%.10g", with a
/// decimal point always present). A value read back from any of the four files equals
/// the written double to within half a unit in the 10th significant digit.
#define DCT_TABLES_SIGNIFICANT_DIGITS 10

/// File names written by dct_tables_write_all inside its directory.
#define DCT_TABLES_CSV_NAME  "calibration.csv"
#define DCT_TABLES_JSON_NAME "calibration.json"
#define DCT_TABLES_DCM_NAME  "calibration.dcm"
#define DCT_TABLES_CDFX_NAME "calibration.cdfx"

/// Calibration-name prefix used when dct_tables.label_prefix is NULL or empty.
#define DCT_TABLES_DEFAULT_PREFIX "DCT"

/// The four weighted terms of the cost (dimensionless), as the search formed them:
/// weight * metric / normalisation. Their sum is the cost unless the search added a
/// penalty (e.g. for an infeasible point); this module does not require equality.
typedef struct dct_tables_cost_terms {
    double hub_speed_std; ///< term of hub_speed_std_rpm
    double stick_slip;    ///< term of stick_slip_count
    double friction_loss; ///< term of friction_loss_j
    double shift_time;    ///< term of shift_time_s
} dct_tables_cost_terms;

/// Search bounds of the two calibration variables at one row. The check requires
/// min < max and the row's value inside [min, max]; a value on a bound (within
/// DCT_TABLES_ON_BOUND_FRACTION of the range) is a warning that names the bound.
/// max_pressure_min_bar is the larger of the problem's bound and the torque-capacity
/// reserve's pressure (reserve_pressure_bar below).
typedef struct dct_tables_bounds {
    double rise_rate_min_bar_per_s;
    double rise_rate_max_bar_per_s;
    double max_pressure_min_bar;
    double max_pressure_max_bar;
} dct_tables_bounds;

/// A value within this fraction of its range from a search bound is "on the bound".
#define DCT_TABLES_ON_BOUND_FRACTION 0.01

/// One table entry: a named life stage ("stage row") or a point on the life axis
/// ("life row"), at one input-torque level. Every double must be finite (the check
/// rejects NaN and Inf, so a search that failed to synchronise must store a finite
/// stand-in, e.g. the time limit, and clear `feasible`).
typedef struct dct_tables_row {
    const char *stage;               ///< stage rows: stage name, required, [A-Za-z0-9_]+ (it becomes
                                     ///< part of DCM/CDFX names); life rows: optional label of the
                                     ///< stage the point falls in (NULL = none), CSV/JSON only
    double life_km;                  ///< life rows: clutch life, km, >= 0; ignored for stage rows
    unsigned level;                  ///< index into dct_tables.levels (the input-torque level)
    double rise_rate_bar_per_s;      ///< the table's on-coming pressure rise rate, bar/s
    double max_pressure_bar;         ///< the table's on-coming maximum pressure, bar
    double cost;                     ///< cost of the table's calibration at this entry (dimensionless)
    double best_cost;                ///< lowest cost any search found for this entry (<= cost)
    double best_rise_rate_bar_per_s; ///< where that lowest cost was found
    double best_max_pressure_bar;
    bool feasible;               ///< the table's calibration met the constraints (synchronised, limits)
    double hub_speed_std_rpm;    ///< on-coming hub speed std (docs/metrics.md), rpm, >= 0
    unsigned stick_slip_count;   ///< stick-slip events (docs/metrics.md)
    double friction_loss_j;      ///< frictional loss, J, >= 0 (written as "friction_loss_J")
    double shift_time_s;         ///< synchronising time, s, >= 0
    double reserve_pressure_bar; ///< lowest maximum pressure whose clutch capacity (mu at lock-up
                                 ///< of this entry's friction) is reserve_factor x the input torque
    double capacity_ratio;       ///< clutch capacity at max_pressure_bar / input torque (>= reserve_factor)
    dct_tables_cost_terms terms; ///< weighted cost terms
    dct_tables_bounds bounds;    ///< search bounds of the two variables at this row
} dct_tables_row;

/// Limits and cost references of one input-torque level (docs/problem-format.md#calibration).
typedef struct dct_tables_level {
    double input_torque_nm; ///< the map's torque axis: engine torque at the shift command, N m
    double throttle;        ///< the throttle that gives it (0..1)
    double ref_hub_speed_std_rpm;
    double ref_stick_slip_count;
    double ref_friction_loss_j;
    double ref_shift_time_s;
    double max_friction_loss_j; ///< a calibration beyond either limit is infeasible
    double max_shift_time_s;
} dct_tables_level;

/// Provenance written into every file (DCM comments, CDFX comment and SW-CS-HISTORY,
/// CSV "#" lines, JSON "provenance"); docs/tables.md.
typedef struct dct_tables_provenance {
    const char *created_utc;     ///< ISO 8601, e.g. "2026-12-17T08:30:00Z", required
    const char *version;         ///< `dctcal --version` text (version and revision), required
    const char *problem_path;    ///< the problem file as given on the command line, required
    const char *problem_sha256;  ///< 64 lower-case hex digits of the problem file, required
    double weight_hub_speed_std; ///< the cost weights
    double weight_stick_slip;
    double weight_friction_loss;
    double weight_shift_time;
    double weight_self_excitation;
    double weight_shuffle;
    double reserve_factor;   ///< torque-capacity reserve at the end of the shift (>= 1)
    double smoothing_weight; ///< weight of the penalty on the change between neighbours
    const char *smoothing;   ///< one line: how the maps were made smooth (docs/calibration.md)
} dct_tables_provenance;

struct dct_labelmap; ///< include/dctcal/labelmap.h

/// A table set: provenance, the torque levels, stage rows and life rows (all borrowed).
/// Rows are level-major: stage_rows[l * stage_count + s], life_rows[l * life_count + i];
/// every level has the same stages (same order) and the same life axis.
typedef struct dct_tables {
    const char *problem;               ///< problem name, required (non-empty)
    const char *method;                ///< search method name, required (non-empty)
    const char *fidelity;              ///< "fast" or "full", required
    uint64_t seed;                     ///< random seed of the search
    const char *git_revision;          ///< source revision; NULL is written as "unknown"
    const char *note;                  ///< free creation note; NULL = ""
    const char *label_prefix;          ///< calibration-name prefix, [A-Za-z_][A-Za-z0-9_]*, e.g. "DCT_K2"
                                       ///< (the on-coming clutch); NULL or "" = DCT_TABLES_DEFAULT_PREFIX;
                                       ///< used only for names the label map does not give
    const struct dct_labelmap *labels; ///< ECU names, axes, units, limits, resolution; NULL = defaults
    dct_tables_provenance provenance;
    const dct_tables_level *levels; ///< input-torque levels, input_torque_nm strictly increasing, >= 1
    size_t level_count;
    const dct_tables_row *stage_rows; ///< level_count x stage_count
    size_t stage_count;               ///< stages per level, >= 1, unique names
    const dct_tables_row *life_rows;  ///< level_count x life_count, life_km strictly increasing per level
    size_t life_count;                ///< life points per level, >= DCT_TABLES_MIN_LIFE_POINTS
} dct_tables;

/// An empty table set: every pointer NULL, counts and seed 0.
dct_tables dct_tables_default(void);

/// Hygiene check before writing (rules in docs/tables.md, "Hygiene"). Writes one line
/// per finding into `report` ("error: ..." or "warning: ...", naming the row, column,
/// value and what was expected) and a final summary line; `report` may be NULL when
/// report_size is 0, and is truncated (always NUL-terminated) when too small.
/// Returns DCT_ERR_VALUE if there is at least one error (nothing may be written), else
/// DCT_OK (warnings only inform). `t` is borrowed.
dct_status dct_tables_check(const dct_tables *t, char *report, size_t report_size);

/// The label map's names for these stages (the tables' stage rows), before anything is searched:
/// every name at most DCT_LABELMAP_NAME_MAX bytes, none given to two outputs, at most
/// DCT_TABLES_MAX_STAGES stages; the check dct_tables_check makes of them. False with the first
/// fault in err.
bool dct_tables_label_names_ok(const struct dct_labelmap *m, const char *const *stages, size_t stage_count, char *err,
                               size_t err_size);

/// Emitters. Each runs dct_tables_check first and writes nothing when it fails
/// (DCT_ERR_VALUE); otherwise it writes `path` atomically (temporary file beside it,
/// fsync, rename; on failure the temporary is removed, an existing `path` is left
/// untouched and DCT_ERR_IO is returned). The check's findings and the outcome
/// ("wrote PATH" or "error: ... PATH ...") are written to `report` as by
/// dct_tables_check.
dct_status dct_tables_write_csv(const dct_tables *t, const char *path, char *report, size_t report_size);
dct_status dct_tables_write_json(const dct_tables *t, const char *path, char *report, size_t report_size);
dct_status dct_tables_write_dcm(const dct_tables *t, const char *path, char *report, size_t report_size);
dct_status dct_tables_write_cdfx(const dct_tables *t, const char *path, char *report, size_t report_size);

/// Checks once, creates `dir` (and parents) if needed, then writes calibration.csv,
/// calibration.json, calibration.dcm and calibration.cdfx in that order. Stops at the
/// first failure: files written before it stay complete and valid (each file is
/// atomic), the failing one is left as it was, later ones are not attempted; the
/// report says which. Returns DCT_OK, DCT_ERR_VALUE (check failed: nothing written,
/// no directory created) or DCT_ERR_IO.
dct_status dct_tables_write_all(const dct_tables *t, const char *dir, char *report, size_t report_size);

#ifdef __cplusplus
}
#endif

#endif
