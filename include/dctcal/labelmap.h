// SPDX-License-Identifier: MIT
/// Label map: how the calibration tables' outputs are named and shaped in the ECU (the
/// label names, units, axes, physical limits and resolution the DCM and CDFX files follow).
/// File format and defaults: docs/tables.md, "Label map".
///
/// A dct_labelmap is a plain value (fixed-size arrays, no pointers): copy it freely.
/// dct_labelmap_free only clears it; it is there so that a later version may allocate.
#ifndef DCTCAL_LABELMAP_H
#define DCTCAL_LABELMAP_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Longest label name (bytes, without the NUL), after "{stage}" is replaced.
#define DCT_LABELMAP_NAME_MAX 127
/// An output's resolution (the step the ECU stores): finer than any ECU stores a rise rate or a
/// pressure, coarser than any range; outside, value / step would lose its meaning.
#define DCT_LABELMAP_RESOLUTION_MIN 1e-9
#define DCT_LABELMAP_RESOLUTION_MAX 1e6
/// Longest unit text (bytes, without the NUL).
#define DCT_LABELMAP_UNIT_MAX 15
/// The placeholder a stage curve's name must hold once; it becomes the stage name.
#define DCT_LABELMAP_STAGE_PLACEHOLDER "{stage}"

/// How an axis is stored in the ECU.
typedef enum dct_labelmap_axis_kind {
    DCT_LABELMAP_AXIS_STANDARD, ///< inline in each table (DCM ST/X in a KENNFELD; CDFX STD_AXIS)
    DCT_LABELMAP_AXIS_SHARED,   ///< one axis object the tables reference (DCM STUETZSTELLENVERTEILUNG
                                ///< + GRUPPENKENNFELD/-KENNLINIE with *SSTX/*SSTY; CDFX COM_AXIS)
    DCT_LABELMAP_AXIS_KIND_COUNT
} dct_labelmap_axis_kind;

/// The two axes of the maps (the stage curves run over the torque axis only).
typedef enum dct_labelmap_axis_id {
    DCT_LABELMAP_AXIS_TORQUE, ///< input torque, the map's X axis
    DCT_LABELMAP_AXIS_LIFE,   ///< clutch life, the map's Y axis
    DCT_LABELMAP_AXIS_COUNT
} dct_labelmap_axis_id;

/// The outputs written to DCM and CDFX.
typedef enum dct_labelmap_output_id {
    DCT_LABELMAP_RISE_RATE_MAP,            ///< rise rate over input torque x life
    DCT_LABELMAP_MAX_PRESSURE_MAP,         ///< maximum pressure over input torque x life
    DCT_LABELMAP_RISE_RATE_STAGE_CURVE,    ///< per life stage: rise rate over input torque
    DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE, ///< per life stage: maximum pressure over input torque
    DCT_LABELMAP_OUTPUT_COUNT
} dct_labelmap_output_id;

typedef struct dct_labelmap_axis {
    char name[DCT_LABELMAP_NAME_MAX + 1]; ///< the shared axis object's name (used only when shared)
    char unit[DCT_LABELMAP_UNIT_MAX + 1]; ///< EINHEIT_X/_Y, UNIT-DISPLAY-NAME
    unsigned point_count;                 ///< points the ECU axis has; 0 = any (the default map)
    dct_labelmap_axis_kind kind;
} dct_labelmap_axis;

typedef struct dct_labelmap_output {
    char name[DCT_LABELMAP_NAME_MAX + 1]; ///< label name; stage curves hold "{stage}" once
    char unit[DCT_LABELMAP_UNIT_MAX + 1]; ///< EINHEIT_W, UNIT-DISPLAY-NAME
    bool has_limits;                      ///< physical limits given
    double min;                           ///< lowest value the ECU takes (when has_limits)
    double max;                           ///< highest value (when has_limits), > min
    double resolution;                    ///< DCM/CDFX values are rounded to a multiple of it; 0 = full precision
} dct_labelmap_output;

typedef struct dct_labelmap {
    char source[256]; ///< the file it was read from, or "default (prefix P)"
    dct_labelmap_axis axes[DCT_LABELMAP_AXIS_COUNT];
    dct_labelmap_output outputs[DCT_LABELMAP_OUTPUT_COUNT];
} dct_labelmap;

/// The map used when a problem names none: names from `prefix` (NULL or "" = "DCT"):
/// <prefix>_RiseRate_Map, <prefix>_MaxPressure_Map, <prefix>_RiseRate_{stage},
/// <prefix>_MaxPressure_{stage}, axes <prefix>_InputTorque_Ax and <prefix>_Life_Ax, both
/// standard, any point count; units Nm, km, bar/s, bar; no limits; full precision.
/// `prefix` is not checked here (dct_tables_check checks dct_tables.label_prefix).
void dct_labelmap_default(const char *prefix, dct_labelmap *map);

/// Reads a label map file (YAML, docs/tables.md "Label map") into *map. On failure *map is
/// the default map of prefix "DCT" and `msg` (NUL-terminated, truncated to msg_size) holds
/// one line "FILE:LINE: key 'x': value 'v': expected ..." (or "FILE: ..." without a line).
/// Returns DCT_OK, DCT_ERR_IO (cannot be opened or read, or larger than 1 MiB),
/// DCT_ERR_VALUE (YAML syntax, unknown/missing/repeated key, bad value) or DCT_ERR_NOMEM.
dct_status dct_labelmap_load(const char *path, dct_labelmap *map, char *msg, size_t msg_size);

/// Clears *map (NULL is accepted).
void dct_labelmap_free(dct_labelmap *map);

/// The stage curve's label name with "{stage}" replaced by `stage` (other outputs: the name).
/// Returns false when it does not fit in out_size (out is then "").
bool dct_labelmap_output_name(const dct_labelmap *map, dct_labelmap_output_id id, const char *stage, char *out,
                              size_t out_size);

/// The value an ECU holds: `v` rounded to the nearest multiple of the output's resolution
/// (half away from zero); `v` unchanged when the resolution is 0.
double dct_labelmap_quantize(const dct_labelmap_output *out, double v);

/// x as the ECU stores it at `step` (0 = full precision) inside [lo, hi]: rounded to the step,
/// and one step inward where rounding would cross a bound x is within (the tables' writer
/// and the map smoothing, which reads directions from these values).
double dct_labelmap_stored(double step, double x, double lo, double hi);

/// Short key of an output or axis as in the file ("rise_rate_map", "input_torque", ...).
const char *dct_labelmap_output_key(dct_labelmap_output_id id);
const char *dct_labelmap_axis_key(dct_labelmap_axis_id id);

#ifdef __cplusplus
}
#endif

#endif
