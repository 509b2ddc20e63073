// SPDX-License-Identifier: MIT
/// Private: what the pieces of the problem loader share (src/problem/).
///
/// The loader makes three passes over one in-memory copy of the file (load.c runs them):
///  1. prepass.c: a libyaml event pre-pass that walks the libcyaml schema (schema.c)
///     alongside the events. It reports syntax and encoding errors with libyaml's line
///     and column, rejects unknown, duplicated and missing keys with their full path, and
///     parses every number strictly (libcyaml 1.3.1 takes "1.0abc" as 1, "010" as 8,
///     "1e3" as an unsigned 1, "nan" and "inf" as numbers, and any word but a few as
///     `true`). It records every key path with its line and text in a key map (keys.c),
///     so the later passes can say where a value came from and whether an optional key
///     was given at all.
///  2. cyaml_load.c: cyaml_load_data with the schema maps the YAML onto the dct_* structs.
///     Its remaining errors (enum strings, string lengths, sequence counts) arrive through
///     the log function and are turned into the same one-line format.
///  3. defaults.c fills absent optional keys, then validate.c checks ranges and references
///     (problem_effects.c those of the `effects` section).
#ifndef DCTCAL_PROBLEM_IMPL_H
#define DCTCAL_PROBLEM_IMPL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <cyaml/cyaml.h>

#include "dctcal/problem.h"

#include "base/printf_check.h"

enum {
    /// Real problem files are a few kB; the caps keep hostile input from taking the machine.
    PROBLEM_MAX_FILE_BYTES = 32 * 1024 * 1024,
    PROBLEM_MAX_NODES = 100000,
    PROBLEM_MAX_CLUTCHES = DCT_PROBLEM_MAX_CLUTCHES,
    PROBLEM_MAX_BODIES = DCT_PROBLEM_MAX_BODIES,
    PROBLEM_MAX_MESHES = DCT_PROBLEM_MAX_MESHES,
    PROBLEM_MAX_ELEMENTS = 1024, ///< per sequence of shafts, frictions, map rows, ...
    PROBLEM_MAX_HARMONICS = 15,
    NAME_MAX_BYTES = 63,
    LABEL_MAX_BYTES = 15,
    MESH_MAX_TEETH = 1000,
    TEXT_MAX_BYTES = 4096,
    PATH_CAP = 256,
    SHOWN_SOURCE_BYTES = 48,                ///< how much of a value a message quotes
    SHOWN_CAP = 4 * SHOWN_SOURCE_BYTES + 8, ///< room for \xHH escapes
    PP_MAX_DEPTH = 16,
    LOG_LINES = 24,
    LOG_LINE_CAP = 256,
    CALIBRATION_MIN_LIFE_POINTS = 7,
    CALIBRATION_MIN_GRID = 2,
    CALIBRATION_MAX_GRID = 201,
    CALIBRATION_MIN_EVALUATIONS = 4,
    CALIBRATION_MAX_EVALUATIONS = 100000,
};

/* ------------------------------------------------------------------------------ */
/* Schema (schema.c)                                                               */
/* ------------------------------------------------------------------------------ */

/// The libcyaml schema of a whole problem file (a pointer to a dct_problem).
extern const cyaml_schema_value_t dct_problem_schema;
/// Used only to free what cyaml_load_data allocated (same allocator, no logging).
extern const cyaml_config_t dct_problem_free_config;

/// The fields of the `effects` section: one optional mapping per effect of the library, each
/// of all its parameter keys (required numbers), built from the table by
/// dct_problem_effects_schema_init (problem_effects.c); NULL-terminated.
extern cyaml_schema_field_t dct_problem_effect_fields[DCT_PROBLEM_MAX_EFFECTS + 1];
/// Builds dct_problem_effect_fields once (thread-safe); before any use of dct_problem_schema.
void dct_problem_effects_schema_init(void);

/// "a number", "one of a, b", ...: what a schema value accepts, for messages.
void dct_problem_describe_schema(const cyaml_schema_value_t *s, char *out, size_t cap);

/* ------------------------------------------------------------------------------ */
/* Key map: every node of the file by path ("bodies[3].inertia_kgm2") (keys.c)     */
/* ------------------------------------------------------------------------------ */

typedef enum node_kind {
    NODE_SCALAR,
    NODE_MAPPING,
    NODE_SEQUENCE
} node_kind;

typedef struct key_entry {
    size_t path_off; ///< into key_map.chars
    size_t text_off; ///< shown scalar text, into key_map.chars ("" for collections)
    unsigned line;   ///< 1-based: line of the key, or of the entry in a sequence
    unsigned column; ///< 1-based
    node_kind kind;
    const cyaml_schema_value_t *schema; ///< borrowed from the static schema
} key_entry;

typedef struct key_map {
    key_entry *entries;
    size_t count, cap;
    char *chars; ///< arena for paths and texts (offsets stay valid across realloc)
    size_t chars_len, chars_cap;
    uint32_t *slots; ///< open addressing, 0 = empty, else entry index + 1
    size_t slot_count;
} key_map;

/// The loaded problem keeps its key map for dct_problem_key_message.
struct dct_problem_keys {
    key_map km;
};

/// Frees the map's arrays and zeroes it.
void dct_problem_key_map_free(key_map *km);
/// The entry of `path`, or NULL.
const key_entry *dct_problem_key_map_find(const key_map *km, const char *path);
/// Adds a path that is known not to be in the map yet; false when memory runs out.
bool dct_problem_key_map_add(key_map *km, const char *path, const char *text, unsigned line, unsigned column,
                             node_kind kind, const cyaml_schema_value_t *schema);
/// Line of `path`, or of its closest ancestor in the file; 0 if none.
unsigned dct_problem_key_map_line(const key_map *km, const char *path);
/// Whether the path made from fmt... was given in the file.
DCT_PRINTF(2, 3)
bool dct_problem_key_map_has(const key_map *km, const char *fmt, ...);

/// Writes "FILE:LINE: <fmt...>" (or "FILE: ..." when line is 0) as one line into err and
/// returns status.
DCT_PRINTF(5, 6)
dct_status dct_problem_set_error(dct_problem_error *err, dct_status status, const char *file, unsigned line,
                                 const char *fmt, ...);

/// The path, or "(top level)" for the empty path of the root.
const char *dct_problem_path_or_top(const char *path);

/* ------------------------------------------------------------------------------ */
/* The passes                                                                      */
/* ------------------------------------------------------------------------------ */

/// Pass 1 (prepass.c): syntax, keys and strict scalars; fills km with every node.
dct_status dct_problem_prepass(const char *file, const unsigned char *buf, size_t len, key_map *km,
                               dct_problem_error *err);
/// Pass 2 (cyaml_load.c): libcyaml maps the file onto a new dct_problem (*out).
dct_status dct_problem_cyaml_load(const char *file, const unsigned char *buf, size_t len, const key_map *km,
                                  dct_problem **out, dct_problem_error *err);
/// Pass 3a (defaults.c): fills the optional keys the file did not give.
void dct_problem_apply_defaults(dct_problem *p, const key_map *km);
/// Pass 3b (validate.c): ranges and references; derives what depends on sound values.
dct_status dct_problem_validate(const char *file, const key_map *km, dct_problem_error *err, dct_problem *p);
/// Pass 3c (problem_effects.c): the `effects` section's ranges and shared fields, compiled
/// into p->effects.
dct_status dct_problem_validate_effects(const char *file, const key_map *km, dct_problem_error *err, dct_problem *p);
/// Pass 3d (validate_ctl.c): the keys of a vehicle's own open-loop controller.
dct_status dct_problem_validate_vehicle_controller(const char *file, const key_map *km, dct_problem_error *err,
                                                   const dct_problem *p);

/* ------------------------------------------------------------------------------ */
/* Names                                                                           */
/* ------------------------------------------------------------------------------ */

/// Index of the element whose `name` member (at name_offset in each stride-byte element)
/// equals name; -1 if none, or if array or name is NULL.
int dct_problem_name_index(const void *array, unsigned count, size_t stride, size_t name_offset, const char *name);

#define NAME_INDEX(array, count, type, wanted)                                                                         \
    dct_problem_name_index(array, count, sizeof(type), offsetof(type, name), wanted)

#endif
