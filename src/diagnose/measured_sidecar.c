// SPDX-License-Identifier: MIT
// The measured shift's JSON sidecar (measured.h, docs/measured-format.md "The sidecar").
//
// jansson reads the text, with the strictness the format asks for: RFC 8259 only (numbers
// without '+', leading zeros, NaN or Infinity; strings of valid UTF-8 and escapes, no
// \u0000), JSON_REJECT_DUPLICATES for a key given twice, and the end-of-file check on (its
// default) for text after the closing '}'. Every number is read as a double
// (JSON_DECODE_INT_AS_REAL): JSON has one number type, and a long integer is a valid one.
// What jansson allows and the sidecar does not (a top-level array, nested values) is
// refused on the tree. jansson's line and column name a syntax error; the tree has no
// positions, so a wrong type or value names the key.
#include <errno.h>
#include <stdbool.h>

#include "base/json.h"
#include "diagnose/measured_impl.h"

enum {
    SIDECAR_MAX_MEMBERS = 256, ///< a real sidecar has five
    JANSSON_SHOWN_CAP = 4 * JSON_ERROR_TEXT_LENGTH + 8,
};

char *dct_measured_sidecar_path(const char *csv_path)
{
    const char *slash = strrchr(csv_path, '/');
    const char *base = slash != NULL ? slash + 1 : csv_path;
    const char *dot = strrchr(base, '.');
    size_t stem = dot != NULL && dot != base ? (size_t)(dot - csv_path) : strlen(csv_path);
    char *p = malloc(stem + sizeof ".json");
    if (p != NULL) {
        memcpy(p, csv_path, stem);
        memcpy(p + stem, ".json", sizeof ".json");
    }
    return p;
}

/// Reads the sidecar file into memory (at most DCT_MEASURED_MAX_SIDECAR_BYTES).
static dct_status read_small_file(const char *path, const char *csv_path, char **out, size_t *len_out, errbuf *e)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int en = errno;
        return measured_fail(e, DCT_ERR_IO, path, 0,
                             "cannot open the sidecar of %s: %s: expected a JSON file beside the CSV", csv_path,
                             strerror(en));
    }
    const size_t cap = DCT_MEASURED_MAX_SIDECAR_BYTES + 1;
    char *buf = malloc(cap + 1);
    if (buf == NULL) {
        fclose(f);
        return measured_fail(e, DCT_ERR_NOMEM, path, 0, "out of memory");
    }
    size_t len = fread(buf, 1, cap, f);
    bool failed = ferror(f) != 0;
    int en = errno;
    fclose(f);
    if (failed) {
        free(buf);
        return measured_fail(e, DCT_ERR_IO, path, 0, "read error: %s: expected a readable sidecar", strerror(en));
    }
    if (len > DCT_MEASURED_MAX_SIDECAR_BYTES) {
        free(buf);
        return measured_fail(e, DCT_ERR_PARSE, path, 0, "file is larger than %zu bytes: expected a small JSON sidecar",
                             DCT_MEASURED_MAX_SIDECAR_BYTES);
    }
    buf[len] = '\0';
    *out = buf;
    *len_out = len;
    return DCT_OK;
}

/// What the sidecar should have had where jansson stopped, by jansson's error code; NULL when
/// jansson's own text already says it ("':' expected near '0'").
static const char *expected_for(const json_error_t *je)
{
    if (strstr(je->text, "expected") != NULL) {
        return NULL;
    }
    switch (json_error_code(je)) {
    case json_error_duplicate_key:
        return "each key once";
    case json_error_invalid_utf8:
        return "UTF-8 text";
    case json_error_null_character:
    case json_error_null_byte_in_key:
        return "no NUL character";
    case json_error_numeric_overflow:
        return "a finite number (within the range of double)";
    case json_error_premature_end_of_input:
        return "the rest of the object (a closing '\"' or '}')";
    case json_error_stack_overflow:
        return "a flat object";
    default:
        return "RFC 8259 JSON (a number without '+', leading zeros, NaN or Infinity; a string of valid escapes "
               "and no raw control character)";
    }
}

/// A syntax error as "SIDECAR:LINE: column C: <jansson's text>: expected ...".
static dct_status jansson_failed(const json_error_t *je, const char *file, errbuf *e)
{
    if (json_error_code(je) == json_error_out_of_memory) {
        return measured_fail(e, DCT_ERR_NOMEM, file, 0, "out of memory");
    }
    // A number beyond the range of double is a bad value, as in the CSV; the rest is syntax.
    const dct_status st = json_error_code(je) == json_error_numeric_overflow ? DCT_ERR_VALUE : DCT_ERR_PARSE;
    char text[JANSSON_SHOWN_CAP];
    if (json_error_code(je) == json_error_null_character) {
        snprintf(text, sizeof text, "\\u0000 in a string"); // jansson's text names its API flag
    } else {
        dct_text_shown(text, sizeof text, je->text, strlen(je->text), JSON_ERROR_TEXT_LENGTH);
    }
    const size_t line = je->line > 0 ? (size_t)je->line : 0;
    const char *expected = expected_for(je);
    char column[32] = ""; // jansson gives column 0 when it stopped at a line break
    if (je->column > 0) {
        snprintf(column, sizeof column, "column %d: ", je->column);
    }
    return measured_fail(e, st, file, line, "%s%s%s%s", column, text, expected != NULL ? ": expected " : "",
                         expected != NULL ? expected : "");
}

/// The sidecar's text as a JSON object, or the message of why not.
static dct_status parse_object(const char *text, size_t len, const char *file, json_t **out, errbuf *e)
{
    if (len >= 3 && memcmp(text, "\xef\xbb\xbf", 3) == 0) {
        text += 3; // UTF-8 byte order mark, as some Windows tools write
        len -= 3;
    }
    size_t blank = 0;
    while (blank < len && text[blank] != '\0' && strchr(" \t\r\n", text[blank]) != NULL) {
        ++blank;
    }
    if (blank == len) {
        return measured_fail(e, DCT_ERR_PARSE, file, 0, "empty file: expected a JSON object {\"stage\": ..., ...}");
    }
    const char *nul = memchr(text, '\0', len);
    if (nul != NULL) { // jansson would report it as an early end of the text
        size_t line = 1, column = 1;
        for (const char *c = text; c < nul; ++c) {
            line += *c == '\n';
            column = *c == '\n' ? 1 : column + 1;
        }
        return measured_fail(e, DCT_ERR_PARSE, file, line,
                             "column %zu: found byte 0x00: expected no NUL byte (a JSON "
                             "text file)",
                             column);
    }
    json_error_t je;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_INT_AS_REAL, &je);
    if (root == NULL) {
        return jansson_failed(&je, file, e);
    }
    if (!json_is_object(root)) {
        json_decref(root); // jansson's only other top level is an array
        return measured_fail(e, DCT_ERR_PARSE, file, 0, "found an array: expected a JSON object starting with '{'");
    }
    *out = root;
    return DCT_OK;
}

/// A flat object of a few members: no value is an object or an array.
static dct_status check_flat(const json_t *root, const char *file, errbuf *e)
{
    if (json_object_size(root) > SIDECAR_MAX_MEMBERS) {
        return measured_fail(e, DCT_ERR_PARSE, file, 0, "more than %d members: expected a small flat object",
                             SIDECAR_MAX_MEMBERS);
    }
    const char *key;
    const json_t *value;
    json_object_foreach((json_t *)root, key, value)
    {
        if (json_is_object(value) || json_is_array(value)) {
            char shown[SHOWN_CAP];
            return measured_fail(e, DCT_ERR_PARSE, file, 0,
                                 "key '%s': nested %s: expected a string or a number (the sidecar is a flat object)",
                                 show(shown, key, strlen(key)), json_is_object(value) ? "object" : "array");
        }
    }
    return DCT_OK;
}

static const char *kind_name(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_STRING:
        return "a string";
    case JSON_INTEGER:
    case JSON_REAL:
        return "a number";
    case JSON_TRUE:
    case JSON_FALSE:
        return "a boolean";
    case JSON_NULL:
        return "null";
    case JSON_OBJECT:
    case JSON_ARRAY:
        break;
    }
    return "a value";
}

/// A flat value as JSON text for a message: a number as its shortest text, the rest as
/// jansson writes it (a string quoted and escaped).
static const char *value_shown(const json_t *v, char out[SHOWN_CAP])
{
    if (json_is_number(v)) {
        char num[NUM_CAP];
        measured_fmt_num(num, json_number_value(v));
        return show(out, num, strlen(num));
    }
    char *text = json_dumps(v, JSON_ENCODE_ANY | JSON_COMPACT);
    if (text == NULL) {
        return show(out, "a value", strlen("a value"));
    }
    show(out, text, strlen(text));
    free(text);
    return out;
}

/// The number member `key`: present and a number (its range is checked by the caller).
static dct_status sidecar_number(const json_t *root, const char *key, const char *meaning, const char *file,
                                 double *out, errbuf *e)
{
    const json_t *v = json_object_get(root, key);
    if (v == NULL) {
        return measured_fail(e, DCT_ERR_VALUE, file, 0, "key '%s' is missing: expected a number (%s)", key, meaning);
    }
    if (!json_is_number(v)) {
        char shown[SHOWN_CAP];
        return measured_fail(e, DCT_ERR_VALUE, file, 0, "key '%s': value %s is %s: expected a number (%s)", key,
                             value_shown(v, shown), kind_name(v), meaning);
    }
    const double x = json_number_value(v);
    *out = x == 0.0 ? 0.0 : x; // -0 is read as 0: a signed zero would print as -0 downstream
    return DCT_OK;
}

static dct_status sidecar_stage(const json_t *root, const char *file, dct_measured *m, errbuf *e)
{
    const json_t *stage = json_object_get(root, "stage");
    char shown[SHOWN_CAP];
    if (stage == NULL) {
        m->stage = NULL; // optional: dctcal identify finds it (docs/measured-format.md)
        return DCT_OK;
    }
    if (!json_is_string(stage)) {
        return measured_fail(e, DCT_ERR_VALUE, file, 0,
                             "key 'stage': value %s is %s: expected a string (the friction life stage, e.g. \"early\")",
                             value_shown(stage, shown), kind_name(stage));
    }
    if (json_string_length(stage) == 0) {
        return measured_fail(e, DCT_ERR_VALUE, file, 0, "key 'stage': value \"\": expected a non-empty stage name");
    }
    m->stage = measured_dup_string(json_string_value(stage)); // jansson refuses \u0000: no NUL inside
    return m->stage != NULL ? DCT_OK : measured_fail(e, DCT_ERR_NOMEM, file, 0, "out of memory");
}

/// The commanded calibration, each value in its physical range.
static dct_status sidecar_values(const json_t *root, const char *file, dct_measured *m, errbuf *e)
{
    char num[NUM_CAP];
    dct_status st = sidecar_stage(root, file, m, e);
    if (st == DCT_OK) {
        st = sidecar_number(root, "rise_rate_bar_per_s", "the commanded pressure rise rate, bar/s", file,
                            &m->rise_rate_bar_per_s, e);
    }
    if (st == DCT_OK && !(m->rise_rate_bar_per_s > 0.0)) {
        st = measured_fail(e, DCT_ERR_VALUE, file, 0,
                           "key 'rise_rate_bar_per_s': value %s: expected > 0 (bar/s; a pressure that does not rise "
                           "never engages the clutch)",
                           measured_fmt_num(num, m->rise_rate_bar_per_s));
    }
    if (st == DCT_OK && !(m->rise_rate_bar_per_s <= DCT_MEASURED_MAX_RISE_RATE_BAR_PER_S)) {
        st = measured_fail(e, DCT_ERR_VALUE, file, 0,
                           "key 'rise_rate_bar_per_s': value %s: expected at most %g bar/s (the physical range)",
                           measured_fmt_num(num, m->rise_rate_bar_per_s), DCT_MEASURED_MAX_RISE_RATE_BAR_PER_S);
    }
    if (st == DCT_OK) {
        st = sidecar_number(root, "max_pressure_bar", "the commanded maximum pressure, bar", file, &m->max_pressure_bar,
                            e);
    }
    if (st == DCT_OK && !(m->max_pressure_bar > 0.0 && m->max_pressure_bar <= DCT_MEASURED_MAX_PRESSURE_BAR)) {
        st = measured_fail(e, DCT_ERR_VALUE, file, 0,
                           "key 'max_pressure_bar': value %s: expected > 0 and at most %g (bar)",
                           measured_fmt_num(num, m->max_pressure_bar), DCT_MEASURED_MAX_PRESSURE_BAR);
    }
    if (st == DCT_OK) {
        st = sidecar_number(root, "throttle", "the throttle, 0 to 1", file, &m->throttle, e);
    }
    if (st == DCT_OK && !(m->throttle >= 0.0 && m->throttle <= 1.0)) {
        st = measured_fail(e, DCT_ERR_VALUE, file, 0, "key 'throttle': value %s: expected a value in [0, 1]",
                           measured_fmt_num(num, m->throttle));
    }
    if (st == DCT_OK) {
        st = sidecar_number(root, "shift_command_s", "the time of the shift command, s, on the CSV's time axis", file,
                            &m->shift_command_s, e);
    }
    return st;
}

dct_status dct_measured_read_sidecar(dct_measured *m, errbuf *e)
{
    char *text = NULL;
    size_t len = 0;
    dct_status st = read_small_file(m->sidecar_path, m->source_path, &text, &len, e);
    json_t *root = NULL;
    if (st == DCT_OK) {
        st = parse_object(text, len, m->sidecar_path, &root, e);
    }
    if (st == DCT_OK) {
        st = check_flat(root, m->sidecar_path, e);
    }
    if (st == DCT_OK) {
        st = sidecar_values(root, m->sidecar_path, m, e);
    }
    json_decref(root);
    free(text);
    return st;
}
