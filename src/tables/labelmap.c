// SPDX-License-Identifier: MIT
// The label map file (docs/tables.md, "Label map"), read in three passes like the problem
// file (src/problem/): libyaml events give syntax errors, repeated keys and the line and text
// of every key; libcyaml maps the file onto a schema (unknown and missing keys, enums, the
// two limits); the values are then checked strictly, citing the key's line.
#include "dctcal/labelmap.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cyaml/cyaml.h>
#include <yaml.h>

#include "base/decimal.h"

enum {
    LM_MAX_FILE_BYTES = 1024 * 1024, ///< a label map is a few hundred bytes
    LM_MAX_KEYS = 256,
    LM_PATH_CAP = 96,
    LM_TEXT_CAP = 64,
    LM_DEPTH = 8,
    LM_LOG_LINES = 16,
    LM_LOG_CAP = 256,
};

/* ---- names and defaults ------------------------------------------------ */

static const char *const output_keys[DCT_LABELMAP_OUTPUT_COUNT] = {"rise_rate_map", "max_pressure_map",
                                                                   "rise_rate_stage_curve", "max_pressure_stage_curve"};
static const char *const axis_keys[DCT_LABELMAP_AXIS_COUNT] = {"input_torque", "life"};

const char *dct_labelmap_output_key(dct_labelmap_output_id id)
{
    return id < DCT_LABELMAP_OUTPUT_COUNT ? output_keys[id] : "?";
}

const char *dct_labelmap_axis_key(dct_labelmap_axis_id id)
{
    return id < DCT_LABELMAP_AXIS_COUNT ? axis_keys[id] : "?";
}

/// Units dctcal writes each quantity in; the map may choose among these spellings only,
/// because the values are physical and never converted.
static const char *const rise_rate_units[] = {"bar/s", NULL};
static const char *const pressure_units[] = {"bar", NULL};
static const char *const torque_units[] = {"Nm", "N m", "N*m", "N.m", NULL};
static const char *const life_units[] = {"km", NULL};

static const char *const *output_units(dct_labelmap_output_id id)
{
    return id == DCT_LABELMAP_RISE_RATE_MAP || id == DCT_LABELMAP_RISE_RATE_STAGE_CURVE ? rise_rate_units
                                                                                        : pressure_units;
}

static const char *const *axis_units(dct_labelmap_axis_id id)
{
    return id == DCT_LABELMAP_AXIS_TORQUE ? torque_units : life_units;
}

void dct_labelmap_default(const char *prefix, dct_labelmap *map)
{
    static const char *const output_parts[DCT_LABELMAP_OUTPUT_COUNT] = {"RiseRate_Map", "MaxPressure_Map",
                                                                        "RiseRate_{stage}", "MaxPressure_{stage}"};
    static const char *const axis_parts[DCT_LABELMAP_AXIS_COUNT] = {"InputTorque_Ax", "Life_Ax"};
    const char *p = (prefix && prefix[0]) ? prefix : "DCT";
    memset(map, 0, sizeof *map);
    snprintf(map->source, sizeof map->source, "default (prefix %s)", p);
    for (int i = 0; i < DCT_LABELMAP_AXIS_COUNT; ++i) {
        dct_labelmap_axis *a = &map->axes[i];
        snprintf(a->name, sizeof a->name, "%.64s_%s", p, axis_parts[i]);
        snprintf(a->unit, sizeof a->unit, "%s", axis_units((dct_labelmap_axis_id)i)[0]);
        a->kind = DCT_LABELMAP_AXIS_STANDARD;
    }
    for (int i = 0; i < DCT_LABELMAP_OUTPUT_COUNT; ++i) {
        dct_labelmap_output *o = &map->outputs[i];
        snprintf(o->name, sizeof o->name, "%.64s_%s", p, output_parts[i]);
        snprintf(o->unit, sizeof o->unit, "%s", output_units((dct_labelmap_output_id)i)[0]);
    }
}

void dct_labelmap_free(dct_labelmap *map)
{
    if (map) {
        memset(map, 0, sizeof *map);
    }
}

bool dct_labelmap_output_name(const dct_labelmap *map, dct_labelmap_output_id id, const char *stage, char *out,
                              size_t out_size)
{
    const char *name = map->outputs[id].name;
    const char *at = strstr(name, DCT_LABELMAP_STAGE_PLACEHOLDER);
    int n;
    if (at && stage) {
        n = snprintf(out, out_size, "%.*s%s%s", (int)(at - name), name, stage,
                     at + strlen(DCT_LABELMAP_STAGE_PLACEHOLDER));
    } else {
        n = snprintf(out, out_size, "%s", name);
    }
    if (n < 0 || (size_t)n >= out_size || (size_t)n > DCT_LABELMAP_NAME_MAX) {
        if (out_size > 0) {
            out[0] = '\0';
        }
        return false;
    }
    return true;
}

double dct_labelmap_stored(double step, double x, double lo, double hi)
{
    if (!(step > 0.0)) {
        return x;
    }
    double q = round(x / step) * step;
    // k * step carries the step's binary rounding (round(9.6 / 0.1) * 0.1 = 9.600000000000001):
    // a multiple within a billionth of a step of a bound is that bound, written as given.
    double tol = 1e-9 * step;
    if (fabs(q - lo) <= tol) q = lo;
    if (fabs(q - hi) <= tol) q = hi;
    // The bounds are constraints (the lower maximum pressure is the torque-capacity reserve):
    // rounding to the step must not cross them, so it steps inward instead.
    if (x >= lo && q < lo) q += step;
    if (x <= hi && q > hi) q -= step;
    return q;
}

double dct_labelmap_quantize(const dct_labelmap_output *out, double v)
{
    if (!(out->resolution > 0.0)) {
        return v;
    }
    return round(v / out->resolution) * out->resolution;
}

/* ---- pass 1: libyaml events -> key lines and texts --------------------- */

typedef struct lm_key {
    char path[LM_PATH_CAP];
    char text[LM_TEXT_CAP]; ///< scalar text ("" for mappings and sequences)
    unsigned line;
    bool truncated; ///< the scalar was longer than text holds
} lm_key;

typedef struct lm_keys {
    lm_key keys[LM_MAX_KEYS];
    size_t count;
} lm_keys;

static const lm_key *keys_find(const lm_keys *k, const char *path)
{
    for (size_t i = 0; i < k->count; ++i) {
        if (strcmp(k->keys[i].path, path) == 0) {
            return &k->keys[i];
        }
    }
    return NULL;
}

static void set_msg(char *msg, size_t size, const char *file, unsigned line, const char *fmt, ...)
{
    if (!msg || size == 0) {
        return;
    }
    int n = line > 0 ? snprintf(msg, size, "%s:%u: ", file, line) : snprintf(msg, size, "%s: ", file);
    if (n < 0 || (size_t)n >= size) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg + n, size - (size_t)n, fmt, ap);
    va_end(ap);
}

typedef struct lm_frame {
    bool is_mapping;
    bool expect_key; ///< mappings: the next scalar is a key
    unsigned entry;  ///< sequences: index of the next entry
    size_t path_len; ///< length of the path before this collection's children
} lm_frame;

/// The path of the node that starts now, appended to `path` (its length before is kept in
/// the frame); false when the map is full or the path too long.
static bool keys_add(lm_keys *k, const char *path, const char *text, unsigned line, bool truncated)
{
    if (k->count >= LM_MAX_KEYS) {
        return false;
    }
    lm_key *e = &k->keys[k->count++];
    snprintf(e->path, sizeof e->path, "%s", path);
    snprintf(e->text, sizeof e->text, "%s", text);
    e->line = line;
    e->truncated = truncated;
    return true;
}

typedef struct lm_walk {
    lm_frame stack[LM_DEPTH];
    int depth;
    char path[LM_PATH_CAP];
    unsigned pending_line; ///< line of the key whose value comes next
} lm_walk;

/// Child path of the node that starts now: key (mapping) or [i] (sequence); false when it
/// does not fit.
static bool walk_child_path(lm_walk *w, const char *key)
{
    lm_frame *f = &w->stack[w->depth - 1];
    size_t n = f->path_len;
    int r = f->is_mapping ? snprintf(w->path + n, sizeof w->path - n, "%s%s", n ? "." : "", key)
                          : snprintf(w->path + n, sizeof w->path - n, "[%u]", f->entry++);
    return r >= 0 && (size_t)r < sizeof w->path - n;
}

/// One event of the walk; returns false with msg set on an error.
static bool walk_event(lm_walk *w, lm_keys *k, const yaml_event_t *ev, const char *file, char *msg, size_t size)
{
    const unsigned line = (unsigned)ev->start_mark.line + 1;
    lm_frame *top = w->depth > 0 ? &w->stack[w->depth - 1] : NULL;
    if (ev->type == YAML_ALIAS_EVENT) {
        set_msg(msg, size, file, line, "aliases are not accepted: expected plain values");
        return false;
    }
    if (ev->type == YAML_MAPPING_END_EVENT || ev->type == YAML_SEQUENCE_END_EVENT) {
        w->depth--;
        if (w->depth > 0) {
            w->path[w->stack[w->depth - 1].path_len] = '\0';
            w->stack[w->depth - 1].expect_key = true;
        }
        return true;
    }
    if (ev->type != YAML_SCALAR_EVENT && ev->type != YAML_MAPPING_START_EVENT &&
        ev->type != YAML_SEQUENCE_START_EVENT) {
        return true;
    }
    if (top && top->is_mapping && top->expect_key) {
        if (ev->type != YAML_SCALAR_EVENT) {
            set_msg(msg, size, file, line, "a key that is not a plain word: expected key: value");
            return false;
        }
        const char *key = (const char *)ev->data.scalar.value;
        if (!walk_child_path(w, key)) {
            set_msg(msg, size, file, line, "key '%.40s': expected a shorter key path", key);
            return false;
        }
        if (keys_find(k, w->path)) {
            set_msg(msg, size, file, line, "key '%s': repeated, expected each key once (first at line %u)", w->path,
                    keys_find(k, w->path)->line);
            return false;
        }
        top->expect_key = false;
        w->pending_line = line;
        return true;
    }
    // A value: the root, a mapping value or a sequence entry.
    unsigned key_line = line;
    if (top) {
        if (top->is_mapping) {
            key_line = w->pending_line;
            top->expect_key = true;
        } else if (!walk_child_path(w, "")) {
            set_msg(msg, size, file, line, "expected a shorter key path");
            return false;
        }
    }
    const char *text = ev->type == YAML_SCALAR_EVENT ? (const char *)ev->data.scalar.value : "";
    size_t len = ev->type == YAML_SCALAR_EVENT ? ev->data.scalar.length : 0;
    if (top && !keys_add(k, w->path, text, key_line, len >= LM_TEXT_CAP)) {
        set_msg(msg, size, file, line, "more than %d keys: expected a label map", LM_MAX_KEYS);
        return false;
    }
    if (ev->type == YAML_SCALAR_EVENT) {
        if (top) {
            w->path[top->path_len] = '\0';
        }
        return true;
    }
    if (w->depth >= LM_DEPTH) {
        set_msg(msg, size, file, line, "nesting deeper than %d: expected a label map", LM_DEPTH);
        return false;
    }
    w->stack[w->depth++] = (lm_frame){ev->type == YAML_MAPPING_START_EVENT, true, 0, strlen(w->path)};
    return true;
}

static dct_status pass_keys(const unsigned char *buf, size_t len, const char *file, lm_keys *k, char *msg, size_t size)
{
    yaml_parser_t parser;
    if (!yaml_parser_initialize(&parser)) {
        set_msg(msg, size, file, 0, "out of memory");
        return DCT_ERR_NOMEM;
    }
    yaml_parser_set_input_string(&parser, buf, len);
    lm_walk w;
    memset(&w, 0, sizeof w);
    dct_status st = DCT_OK;
    for (bool done = false; !done && st == DCT_OK;) {
        yaml_event_t ev;
        if (!yaml_parser_parse(&parser, &ev)) {
            set_msg(msg, size, file, (unsigned)parser.problem_mark.line + 1, "YAML syntax: %s: expected a YAML mapping",
                    parser.problem ? parser.problem : "malformed");
            st = DCT_ERR_VALUE;
            break;
        }
        done = ev.type == YAML_STREAM_END_EVENT;
        if (ev.type == YAML_DOCUMENT_START_EVENT && w.depth == 0 && k->count > 0) {
            set_msg(msg, size, file, (unsigned)ev.start_mark.line + 1, "a second YAML document: expected one");
            st = DCT_ERR_VALUE;
        } else if (!walk_event(&w, k, &ev, file, msg, size)) {
            st = DCT_ERR_VALUE;
        }
        yaml_event_delete(&ev);
    }
    yaml_parser_delete(&parser);
    return st;
}

/* ---- pass 2: libcyaml schema ------------------------------------------- */

typedef struct lm_axis_doc {
    char *name;
    char *unit;
    unsigned points;
    dct_labelmap_axis_kind kind;
} lm_axis_doc;

typedef struct lm_output_doc {
    char *name;
    char *unit;
    double *limits;
    unsigned limits_count;
    double resolution;
} lm_output_doc;

typedef struct lm_doc {
    char *format;
    unsigned format_version;
    lm_axis_doc axes[DCT_LABELMAP_AXIS_COUNT];
    lm_output_doc outputs[DCT_LABELMAP_OUTPUT_COUNT];
} lm_doc;

static const cyaml_strval_t kind_strings[] = {
    {"standard", DCT_LABELMAP_AXIS_STANDARD},
    {"shared", DCT_LABELMAP_AXIS_SHARED},
};

#define LM_STR(key, flags, type, member) CYAML_FIELD_STRING_PTR(key, flags, type, member, 0, CYAML_UNLIMITED)

static const cyaml_schema_field_t axis_fields[] = {
    LM_STR("name", CYAML_FLAG_POINTER, lm_axis_doc, name),
    LM_STR("unit", CYAML_FLAG_POINTER, lm_axis_doc, unit),
    CYAML_FIELD_UINT("points", CYAML_FLAG_DEFAULT, lm_axis_doc, points),
    CYAML_FIELD_ENUM("kind", CYAML_FLAG_STRICT, lm_axis_doc, kind, kind_strings, CYAML_ARRAY_LEN(kind_strings)),
    CYAML_FIELD_END,
};

static const cyaml_schema_value_t limit_entry = {CYAML_VALUE_FLOAT(CYAML_FLAG_DEFAULT, double)};

static const cyaml_schema_field_t output_fields[] = {
    LM_STR("name", CYAML_FLAG_POINTER, lm_output_doc, name),
    LM_STR("unit", CYAML_FLAG_POINTER, lm_output_doc, unit),
    CYAML_FIELD_SEQUENCE("limits", CYAML_FLAG_POINTER | CYAML_FLAG_OPTIONAL, lm_output_doc, limits, &limit_entry, 2, 2),
    CYAML_FIELD_FLOAT("resolution", CYAML_FLAG_OPTIONAL, lm_output_doc, resolution),
    CYAML_FIELD_END,
};

#define AXIS_FIELD(name, index)                                                                                        \
    {                                                                                                                  \
        .key = name, .value = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, lm_axis_doc, axis_fields)},                     \
        .data_offset = (index) * sizeof(lm_axis_doc)                                                                   \
    }
#define OUTPUT_FIELD(name, index)                                                                                      \
    {                                                                                                                  \
        .key = name, .value = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, lm_output_doc, output_fields)},                 \
        .data_offset = (index) * sizeof(lm_output_doc)                                                                 \
    }

static const cyaml_schema_field_t axes_fields[] = {
    AXIS_FIELD("input_torque", DCT_LABELMAP_AXIS_TORQUE),
    AXIS_FIELD("life", DCT_LABELMAP_AXIS_LIFE),
    CYAML_FIELD_END,
};

static const cyaml_schema_field_t outputs_fields[] = {
    OUTPUT_FIELD("rise_rate_map", DCT_LABELMAP_RISE_RATE_MAP),
    OUTPUT_FIELD("max_pressure_map", DCT_LABELMAP_MAX_PRESSURE_MAP),
    OUTPUT_FIELD("rise_rate_stage_curve", DCT_LABELMAP_RISE_RATE_STAGE_CURVE),
    OUTPUT_FIELD("max_pressure_stage_curve", DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE),
    CYAML_FIELD_END,
};

/// The two sections are mappings laid over the arrays of lm_doc (their fields' offsets count
/// from the array's start).
static const cyaml_schema_field_t doc_fields[] = {
    LM_STR("format", CYAML_FLAG_POINTER, lm_doc, format),
    CYAML_FIELD_UINT("format_version", CYAML_FLAG_DEFAULT, lm_doc, format_version),
    {.key = "axes",
     .value = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, lm_axis_doc[DCT_LABELMAP_AXIS_COUNT], axes_fields)},
     .data_offset = offsetof(lm_doc, axes)},
    {.key = "outputs",
     .value = {CYAML_VALUE_MAPPING(CYAML_FLAG_DEFAULT, lm_output_doc[DCT_LABELMAP_OUTPUT_COUNT], outputs_fields)},
     .data_offset = offsetof(lm_doc, outputs)},
    CYAML_FIELD_END,
};

static const cyaml_schema_value_t doc_schema = {CYAML_VALUE_MAPPING(CYAML_FLAG_POINTER, lm_doc, doc_fields)};

typedef struct lm_log {
    char lines[LM_LOG_LINES][LM_LOG_CAP];
    unsigned count;
} lm_log;

static void log_collect(cyaml_log_t level, void *ctx, const char *fmt, va_list args)
{
    lm_log *b = ctx;
    if (level < CYAML_LOG_ERROR || b->count >= LM_LOG_LINES) {
        return;
    }
    char *line = b->lines[b->count++];
    vsnprintf(line, LM_LOG_CAP, fmt, args);
    line[strcspn(line, "\r\n")] = '\0';
}

/// libcyaml's log ("Load: <message>", then "  in mapping field 'k' (line: L, ...)" from the
/// innermost out) as one message in the project's format.
static void cyaml_message(const lm_log *log, cyaml_err_t cerr, const char *file, const lm_keys *k, char *msg,
                          size_t size)
{
    const char *what = cyaml_strerror(cerr);
    char frames[LM_DEPTH][48];
    unsigned lines[LM_DEPTH], n = 0;
    for (unsigned i = 0; i < log->count; ++i) {
        const char *l = log->lines[i];
        unsigned line = 0, column = 0;
        if (strncmp(l, "Load: ", 6) == 0 && strcmp(l + 6, "Backtrace:") != 0 && what == cyaml_strerror(cerr)) {
            what = l + 6;
        } else if (n < LM_DEPTH &&
                   sscanf(l, "  in mapping field '%47[^']' (line: %u, column: %u)", frames[n], &line, &column) >= 1) {
            lines[n++] = line;
        }
    }
    const char *missing = strncmp(what, "Missing required mapping field: ", 32) == 0 ? what + 32 : NULL;
    const char *unknown = strncmp(what, "Unexpected key: ", 16) == 0 ? what + 16 : NULL;
    // For a missing field the innermost frame is the last field that was present.
    const unsigned skip = missing && n > 0 ? 1 : 0;
    char path[LM_PATH_CAP] = "";
    size_t o = 0;
    for (unsigned i = n; i > skip && o < sizeof path; --i) {
        int r = snprintf(path + o, sizeof path - o, "%s%s", o ? "." : "", frames[i - 1]);
        o += r > 0 ? (size_t)r : 0;
    }
    const lm_key *parent = keys_find(k, path);
    if ((missing || unknown) && o < sizeof path) {
        snprintf(path + o, sizeof path - o, "%s%s", o ? "." : "", missing ? missing : unknown);
    }
    const lm_key *e = keys_find(k, path);
    unsigned line = e ? e->line : parent ? parent->line : (n > skip ? lines[skip] : 0);
    const char *shown = path[0] ? path : "(top level)";
    if (missing) {
        set_msg(msg, size, file, line, "key '%s': missing, expected it (docs/tables.md, \"Label map\")", shown);
    } else if (unknown) {
        set_msg(msg, size, file, line, "key '%s': unknown, expected a key of docs/tables.md, \"Label map\"", shown);
    } else if (strncmp(what, "Invalid ENUM value", 18) == 0) {
        set_msg(msg, size, file, line, "key '%s': value '%s': expected standard or shared", shown, e ? e->text : "");
    } else if (strncmp(what, "Insufficient entries", 20) == 0 || strncmp(what, "Excessive entries", 17) == 0) {
        set_msg(msg, size, file, line, "key '%s': expected exactly 2 entries [min, max]", shown);
    } else {
        set_msg(msg, size, file, line,
                "key '%s': %s%s%sexpected input matching docs/tables.md, \"Label map\" "
                "(libcyaml: %s)",
                shown, e ? "value '" : "", e ? e->text : "", e ? "': " : "", what);
    }
}

/* ---- pass 3: values ---------------------------------------------------- */

/// Strict number, the problem file's grammar (base/decimal.h): the whole text, decimal (strtod
/// alone takes hex "0x10" and leading spaces, libcyaml "1.0abc" as 1 and "nan" as a number),
/// finite, no underflow to 0 and no signed zero ("-0" would print as -0.0 in the tables).
static bool strict_number(const lm_key *e, double *out)
{
    if (!e || e->truncated || !e->text[0]) {
        return false;
    }
    size_t len = strlen(e->text);
    if (!dct_decimal_syntax_ok(e->text, len) || dct_decimal_is_negative_zero(e->text, len)) {
        return false;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(e->text, &end);
    if (end == e->text || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

/// Strict whole number, as in the problem file: decimal digits only, no sign, no leading zero
/// (libcyaml reads "013" as octal 11), at most `max`.
static bool strict_count(const lm_key *e, unsigned max, unsigned *out)
{
    if (!e || e->truncated || !e->text[0]) {
        return false;
    }
    const char *s = e->text;
    size_t len = strlen(s);
    if (strspn(s, "0123456789") != len || (s[0] == '0' && len > 1) || len > 9) {
        return false;
    }
    unsigned long v = strtoul(s, NULL, 10);
    if (v > max) {
        return false;
    }
    *out = (unsigned)v;
    return true;
}

/// A label name: [A-Za-z_][A-Za-z0-9_.]*, with the stage placeholder taken as a word.
static bool valid_name(const char *s, bool stage_curve)
{
    const char *ph = DCT_LABELMAP_STAGE_PLACEHOLDER;
    const char *at = strstr(s, ph);
    if (stage_curve != (at != NULL) || (at && strstr(at + 1, ph))) {
        return false;
    }
    if (!s[0] || (s[0] >= '0' && s[0] <= '9') || s[0] == '.') {
        return false;
    }
    for (const char *p = s; *p; ++p) {
        if (p == at) {
            p += strlen(ph) - 1;
            continue;
        }
        char c = *p;
        bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
        if (!ok) {
            return false;
        }
    }
    return strlen(s) <= DCT_LABELMAP_NAME_MAX;
}

static bool unit_allowed(const char *unit, const char *const *units, char *list, size_t size)
{
    size_t o = 0;
    bool found = false;
    for (int i = 0; units[i]; ++i) {
        found = found || strcmp(unit, units[i]) == 0;
        int r = snprintf(list + o, size - o, "%s'%s'", i ? ", " : "", units[i]);
        o += r > 0 && (size_t)r < size - o ? (size_t)r : 0;
    }
    return found;
}

typedef struct lm_ctx {
    const char *file;
    const lm_keys *keys;
    char *msg;
    size_t size;
} lm_ctx;

/// Error at `path` quoting its text: "FILE:LINE: key 'path': value 'v': expected ...".
static dct_status bad(const lm_ctx *c, const char *path, const char *expected)
{
    const lm_key *e = keys_find(c->keys, path);
    set_msg(c->msg, c->size, c->file, e ? e->line : 0, "key '%s': value '%s%s': expected %s", path, e ? e->text : "",
            e && e->truncated ? "..." : "", expected);
    return DCT_ERR_VALUE;
}

static dct_status check_name_unit(const lm_ctx *c, const char *section, const char *key, const char *name,
                                  const char *unit, bool stage_curve, char *out_name, char *out_unit,
                                  const char *const *units)
{
    char path[LM_PATH_CAP], list[128];
    snprintf(path, sizeof path, "%s.%s.name", section, key);
    if (!valid_name(name, stage_curve)) {
        return bad(c, path,
                   stage_curve ? "a label name of [A-Za-z_][A-Za-z0-9_.]* holding {stage} once (at most 127 bytes)"
                               : "a label name of [A-Za-z_][A-Za-z0-9_.]* (at most 127 bytes, no {stage})");
    }
    snprintf(out_name, DCT_LABELMAP_NAME_MAX + 1, "%s", name);
    snprintf(path, sizeof path, "%s.%s.unit", section, key);
    if (!unit_allowed(unit, units, list, sizeof list)) {
        char expected[192];
        snprintf(expected, sizeof expected, "one of %s (values are physical; dctcal does not convert units)", list);
        return bad(c, path, expected);
    }
    snprintf(out_unit, DCT_LABELMAP_UNIT_MAX + 1, "%s", unit);
    return DCT_OK;
}

static dct_status check_axis(const lm_ctx *c, const lm_axis_doc *d, dct_labelmap_axis_id id, dct_labelmap_axis *a)
{
    dct_status st =
        check_name_unit(c, "axes", axis_keys[id], d->name, d->unit, false, a->name, a->unit, axis_units(id));
    if (st != DCT_OK) {
        return st;
    }
    char path[LM_PATH_CAP];
    snprintf(path, sizeof path, "axes.%s.points", axis_keys[id]);
    unsigned points = 0;
    if (!strict_count(keys_find(c->keys, path), 1000, &points) || points < 1) {
        return bad(c, path, "a whole number of points, 1 .. 1000 (decimal digits, no leading zero)");
    }
    (void)d->points; // libcyaml's reading: octal for a leading zero
    a->point_count = points;
    a->kind = d->kind;
    return DCT_OK;
}

static dct_status check_output(const lm_ctx *c, const lm_output_doc *d, dct_labelmap_output_id id,
                               dct_labelmap_output *o)
{
    bool stage_curve = id == DCT_LABELMAP_RISE_RATE_STAGE_CURVE || id == DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE;
    dct_status st = check_name_unit(c, "outputs", output_keys[id], d->name, d->unit, stage_curve, o->name, o->unit,
                                    output_units(id));
    if (st != DCT_OK) {
        return st;
    }
    char path[LM_PATH_CAP];
    if (d->limits) {
        double lim[2];
        for (int i = 0; i < 2; ++i) {
            snprintf(path, sizeof path, "outputs.%s.limits[%d]", output_keys[id], i);
            if (!strict_number(keys_find(c->keys, path), &lim[i])) {
                return bad(c, path, "a finite decimal number (like 0, -0.5 or 2.5e-3; no hex, no -0)");
            }
        }
        if (!(lim[0] < lim[1])) {
            snprintf(path, sizeof path, "outputs.%s.limits[1]", output_keys[id]);
            return bad(c, path, "a maximum above the minimum: limits [min, max]");
        }
        o->has_limits = true;
        o->min = lim[0];
        o->max = lim[1];
    }
    snprintf(path, sizeof path, "outputs.%s.resolution", output_keys[id]);
    const lm_key *e = keys_find(c->keys, path);
    if (e) {
        double r = 0.0;
        if (!strict_number(e, &r) || !(r >= DCT_LABELMAP_RESOLUTION_MIN && r <= DCT_LABELMAP_RESOLUTION_MAX)) {
            return bad(c, path, "a number from 1e-9 to 1e6 (the step the ECU stores the value in)");
        }
        if (o->has_limits && r > o->max - o->min) {
            return bad(c, path, "a step no larger than the limits' range");
        }
        o->resolution = r;
    }
    return DCT_OK;
}

/// Names must differ: an ECU has one object per name.
static dct_status check_unique(const lm_ctx *c, const dct_labelmap *m)
{
    const char *names[DCT_LABELMAP_OUTPUT_COUNT + DCT_LABELMAP_AXIS_COUNT];
    char paths[DCT_LABELMAP_OUTPUT_COUNT + DCT_LABELMAP_AXIS_COUNT][LM_PATH_CAP];
    int n = 0;
    for (int i = 0; i < DCT_LABELMAP_OUTPUT_COUNT; ++i, ++n) {
        names[n] = m->outputs[i].name;
        snprintf(paths[n], LM_PATH_CAP, "outputs.%s.name", output_keys[i]);
    }
    for (int i = 0; i < DCT_LABELMAP_AXIS_COUNT; ++i) {
        if (m->axes[i].kind == DCT_LABELMAP_AXIS_SHARED) {
            names[n] = m->axes[i].name;
            snprintf(paths[n++], LM_PATH_CAP, "axes.%s.name", axis_keys[i]);
        }
    }
    for (int i = 1; i < n; ++i) {
        for (int j = 0; j < i; ++j) {
            if (strcmp(names[i], names[j]) == 0) {
                char expected[LM_PATH_CAP + 48];
                snprintf(expected, sizeof expected, "a name other than that of %s", paths[j]);
                return bad(c, paths[i], expected);
            }
        }
    }
    return DCT_OK;
}

static dct_status check_doc(const lm_ctx *c, const lm_doc *d, dct_labelmap *m)
{
    if (strcmp(d->format, "dctcal-label-map") != 0) {
        return bad(c, "format", "dctcal-label-map");
    }
    unsigned v = 0;
    if (!strict_count(keys_find(c->keys, "format_version"), 1000, &v) || v != 1) {
        return bad(c, "format_version", "1");
    }
    dct_status st = DCT_OK;
    for (int i = 0; i < DCT_LABELMAP_AXIS_COUNT && st == DCT_OK; ++i) {
        st = check_axis(c, &d->axes[i], (dct_labelmap_axis_id)i, &m->axes[i]);
    }
    for (int i = 0; i < DCT_LABELMAP_OUTPUT_COUNT && st == DCT_OK; ++i) {
        st = check_output(c, &d->outputs[i], (dct_labelmap_output_id)i, &m->outputs[i]);
    }
    return st == DCT_OK ? check_unique(c, m) : st;
}

/* ---- the loader -------------------------------------------------------- */

static dct_status read_file(const char *path, unsigned char **buf, size_t *len, char *msg, size_t size)
{
    *buf = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) {
        set_msg(msg, size, path, 0, "cannot open the label map: %s", strerror(errno));
        return DCT_ERR_IO;
    }
    unsigned char *b = malloc(LM_MAX_FILE_BYTES + 1);
    size_t n = b ? fread(b, 1, LM_MAX_FILE_BYTES + 1, f) : 0;
    bool failed = ferror(f) != 0;
    fclose(f);
    if (!b) {
        set_msg(msg, size, path, 0, "out of memory");
        return DCT_ERR_NOMEM;
    }
    if (failed || n > LM_MAX_FILE_BYTES) {
        free(b);
        set_msg(msg, size, path, 0, failed ? "cannot read the label map" : "larger than 1 MiB: expected a label map");
        return DCT_ERR_IO;
    }
    *buf = b;
    *len = n;
    return DCT_OK;
}

dct_status dct_labelmap_load(const char *path, dct_labelmap *map, char *msg, size_t msg_size)
{
    dct_labelmap_default(NULL, map);
    if (msg && msg_size) {
        msg[0] = '\0';
    }
    unsigned char *buf = NULL;
    size_t len = 0;
    dct_status st = read_file(path, &buf, &len, msg, msg_size);
    lm_keys *keys = st == DCT_OK ? calloc(1, sizeof *keys) : NULL;
    if (st == DCT_OK && !keys) {
        set_msg(msg, msg_size, path, 0, "out of memory");
        st = DCT_ERR_NOMEM;
    }
    if (st == DCT_OK) {
        st = pass_keys(buf, len, path, keys, msg, msg_size);
    }
    if (st == DCT_OK && keys->count == 0) {
        // A file of plain text parses as one YAML scalar, with no key: say what it is. Blank and
        // comment-only lines are nothing.
        bool blank = true, comment = false, line_start = true;
        for (size_t i = 0; i < len && blank; ++i) {
            unsigned char ch = buf[i];
            if (ch == '\n') {
                comment = false;
                line_start = true;
            } else if (!comment && ch == '#' && line_start) {
                comment = true;
            } else if (!comment && ch != ' ' && ch != '\t' && ch != '\r') {
                blank = false;
            }
        }
        set_msg(msg, msg_size, path, 0,
                blank ? "empty: expected a YAML mapping (docs/tables.md, \"Label map\")"
                      : "no key: expected a YAML mapping of the label map's keys (docs/tables.md, \"Label map\")");
        st = DCT_ERR_VALUE;
    }
    lm_doc *doc = NULL;
    if (st == DCT_OK) {
        lm_log log = {.count = 0};
        const cyaml_config_t config = {
            .log_fn = log_collect,
            .log_ctx = &log,
            .mem_fn = cyaml_mem,
            .log_level = CYAML_LOG_ERROR,
            .flags = (cyaml_cfg_flags_t)(CYAML_CFG_DEFAULT | CYAML_CFG_NO_ALIAS),
        };
        cyaml_err_t cerr = cyaml_load_data(buf, len, &config, &doc_schema, (cyaml_data_t **)&doc, NULL);
        if (cerr != CYAML_OK) {
            cyaml_message(&log, cerr, path, keys, msg, msg_size);
            st = cerr == CYAML_ERR_OOM ? DCT_ERR_NOMEM : DCT_ERR_VALUE;
            doc = NULL;
        }
    }
    if (st == DCT_OK) {
        dct_labelmap m;
        memset(&m, 0, sizeof m);
        lm_ctx c = {path, keys, msg, msg_size};
        st = check_doc(&c, doc, &m);
        if (st == DCT_OK) {
            snprintf(m.source, sizeof m.source, "%s", path);
            *map = m;
        }
    }
    if (doc) {
        const cyaml_config_t free_config = {.mem_fn = cyaml_mem, .log_level = CYAML_LOG_ERROR};
        cyaml_free(&free_config, &doc_schema, doc, 0);
    }
    free(keys);
    free(buf);
    return st;
}
