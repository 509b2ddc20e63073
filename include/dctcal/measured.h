// SPDX-License-Identifier: MIT
/// A measured shift: the CSV a calibration engineer's data recorder wrote, and the
/// JSON sidecar beside it with the calibration that was commanded.
///
/// The CSV has a header row and one row per sample on a uniform time grid; the
/// columns are found by name (any order, extra columns ignored). The sidecar has
/// the same path with the extension replaced by `.json` (shift1.csv -> shift1.json).
/// docs/measured-format.md lists every column with its unit, the sidecar keys and
/// every error message. A loaded shift is immutable data: nothing here modifies it.
#ifndef DCTCAL_MEASURED_H
#define DCTCAL_MEASURED_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Fewest samples a measured shift may have.
#define DCT_MEASURED_MIN_SAMPLES 20
/// Sample rate range accepted, Hz.
#define DCT_MEASURED_MIN_RATE_HZ 50.0
#define DCT_MEASURED_MAX_RATE_HZ 100000.0
/// Every time step must be within this fraction of the median step.
#define DCT_MEASURED_RATE_TOLERANCE 0.01
/// Longest CSV line accepted, bytes (without the line end).
#define DCT_MEASURED_MAX_LINE_BYTES ((size_t)1 << 20)
/// Largest sidecar accepted, bytes.
#define DCT_MEASURED_MAX_SIDECAR_BYTES ((size_t)1 << 16)
/// Most samples a file may have (2000 s at 2 kHz; about 400 MB of columns).
#define DCT_MEASURED_MAX_SAMPLES 4000000
/// Physical range of each channel (docs/measured-format.md): a value beyond it is refused
/// at load, with the file, line and column named. Generous: far outside any car's operation.
#define DCT_MEASURED_MAX_TIME_S              1e6     ///< |time_s| <= this, s
#define DCT_MEASURED_MAX_SPEED_RPM           50000.0 ///< |every shaft speed| <= this, rpm
#define DCT_MEASURED_MIN_PRESSURE_BAR        -5.0    ///< pressures (commanded, measured) >= this, bar (sensor offset)
#define DCT_MEASURED_MAX_PRESSURE_BAR        100.0   ///< pressures, and the sidecar's max_pressure_bar, <= this, bar
#define DCT_MEASURED_MAX_VEHICLE_SPEED_KMH   500.0   ///< |vehicle_speed_kmh| <= this
#define DCT_MEASURED_MAX_TORQUE_NM           5000.0  ///< |engine_torque_Nm| <= this
#define DCT_MEASURED_MAX_RISE_RATE_BAR_PER_S 10000.0 ///< the sidecar's rise_rate_bar_per_s <= this

/// A measured shift. Every array has sample_count entries and is owned by the struct;
/// an optional column that the CSV does not have is NULL.
typedef struct dct_measured {
    size_t sample_count;   ///< >= DCT_MEASURED_MIN_SAMPLES
    double sample_rate_hz; ///< (sample_count - 1) / (last time - first time), in [50, 100000] Hz

    // Required columns.
    double *time_s;                 ///< s, strictly increasing, every step within 1 % of the median step
    double *engine_speed_rpm;       ///< rpm
    double *drum_speed_rpm;         ///< rpm, the clutch drum (engine side of both clutches)
    double *odd_hub_speed_rpm;      ///< rpm, hub of the odd-gear clutch
    double *even_hub_speed_rpm;     ///< rpm, hub of the even-gear clutch
    double *odd_pressure_cmd_bar;   ///< bar, commanded pressure of the odd clutch
    double *even_pressure_cmd_bar;  ///< bar, commanded pressure of the even clutch
    double *output_shaft_speed_rpm; ///< rpm
    double *vehicle_speed_kmh;      ///< km/h

    // Optional columns (NULL when absent).
    double *odd_pressure_bar;  ///< bar, measured pressure of the odd clutch
    double *even_pressure_bar; ///< bar, measured pressure of the even clutch
    double *engine_torque_nm;  ///< N m, column "engine_torque_Nm" (or "engine_torque_nm"): the engine controller's
                               ///< reported torque as logged (held at its bus rate, not resampled)

    // Sidecar: the commanded calibration.
    char *stage; ///< friction life stage name, non-empty, owned
    /// Replay at the friction law of the clutch life life_km instead of at `stage` (dctcal
    /// diagnose --life-km: a vehicle's problem from recalibrate holds its fitted law at its life).
    bool at_life;
    double life_km;             ///< km, with at_life
    double rise_rate_bar_per_s; ///< bar/s, > 0
    double max_pressure_bar;    ///< bar, > 0
    double throttle;            ///< 0..1
    double shift_command_s;     ///< s, inside [time_s[0], time_s[sample_count - 1]]

    char *source_path;  ///< the CSV path as given, owned copy
    char *sidecar_path; ///< the sidecar path derived from it, owned copy
} dct_measured;

/// Loads a measured shift and its sidecar. On success *out owns a shift to free with
/// dct_measured_free. On failure *out is NULL and, when err is not NULL and err_size
/// > 0, err holds one line "FILE:LINE: ...: expected ..." (FILE is the CSV or the
/// sidecar, whichever is at fault; LINE is omitted when no line applies).
/// Returns DCT_OK;
/// DCT_ERR_IO: the CSV cannot be opened or read, or the sidecar is missing or unreadable;
/// DCT_ERR_PARSE: a malformed CSV line (bad quoting, wrong cell count, a non-numeric
///   cell, a line longer than DCT_MEASURED_MAX_LINE_BYTES) or malformed sidecar JSON;
/// DCT_ERR_VALUE: NaN, Inf or empty cell; a value outside its channel's physical range;
///   more than DCT_MEASURED_MAX_SAMPLES samples; time not strictly increasing; a missing or
///   repeated column; no header or no data; a non-uniform time grid or a rate outside
///   [50 Hz, 100 kHz]; fewer than 20 samples; a sidecar key missing, of the wrong type
///   or out of range; shift_command_s outside the recorded time span;
/// DCT_ERR_NOMEM: out of memory.
dct_status dct_measured_load(const char *csv_path, dct_measured **out, char *err, size_t err_size);

/// A copy of `measured` holding only its samples with from_s <= time_s <= to_s (the
/// sidecar values are kept; shift_command_s must lie inside). DCT_ERR_VALUE when fewer
/// than DCT_MEASURED_MIN_SAMPLES remain or the command is outside, DCT_ERR_NOMEM.
dct_status dct_measured_window(const dct_measured *measured, double from_s, double to_s, dct_measured **out);

/// True when a and b are the same shift however their files were written (line ends, number
/// formatting, column order, extra or dropped columns, another clock origin, a cut): the same
/// stage (or one sidecar gives none), and rise rate and max pressure that agree; the samples of the shorter, aligned on the
/// shift command, are samples of the longer, with every time (after the command) and every
/// channel present in both agreeing. Two numbers agree when they differ by at most one unit of
/// the last written digit of each (read from the parsed value; docs/diagnose.md). When true and
/// how is not NULL, how holds a short account ("the same 462 samples", "..., the times of B
/// offset by +100 s"). Sample values are compared, not resampled: a copy on another time grid
/// (resampled, or moved by a fraction of a step) differs.
bool dct_measured_same_shift(const dct_measured *a, const dct_measured *b, char *how, size_t how_size);

/// Frees a shift from dct_measured_load. Accepts NULL.
void dct_measured_free(dct_measured *measured);

/// The array of the column called `name` (a CSV column name of
/// docs/measured-format.md, e.g. "time_s", "engine_torque_Nm" or its accepted
/// spelling "engine_torque_nm"), borrowed from
/// `measured`; NULL when the column is optional and absent, the name is unknown, or
/// either argument is NULL.
const double *dct_measured_column(const dct_measured *measured, const char *name);

#ifdef __cplusplus
}
#endif

#endif
