// SPDX-License-Identifier: MIT
// Measured-shift reader (measured.h, docs/measured-format.md): the CSV and the public API;
// the JSON sidecar is read by measured_sidecar.c (with jansson).
//
// The CSV is read as a stream of lines through a fixed chunk buffer and a line
// buffer capped at DCT_MEASURED_MAX_LINE_BYTES, so a hostile file costs at most
// about 2 MiB of line memory (the buffer doubles) plus the columns it really has. Cells are split in
// place (RFC 4180 subset: comma, optional double quotes with "" for a quote, LF or
// CRLF, no newline inside quotes). Only the cells of the known columns are parsed,
// and each one must be a whole decimal number: strtod alone would also take hex,
// "nan", "inf" and "1.5abc" (stopping at 'a').
#include "dctcal/measured.h"

#include <assert.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/decimal.h"
#include "base/grow.h"
#include "diagnose/measured_impl.h"

enum {
    CHUNK_BYTES = 1 << 16, ///< read size of the CSV stream
    FIRST_CAPACITY = 256,  ///< samples allocated before the first growth
};

/* ------------------------------------------------------------------------------ */
/* Columns                                                                         */
/* ------------------------------------------------------------------------------ */

typedef struct column_spec {
    const char *name;  ///< CSV header name
    const char *alias; ///< accepted second spelling, or NULL
    size_t offset;     ///< of the double* member in dct_measured
    bool required;
    double min, max; ///< physical range (docs/measured-format.md): beyond it the value is not a measurement
    const char *unit;
} column_spec;

// The simulator writes "engine_torque_nm" (trace.h naming); the recorder format says
// "engine_torque_Nm". Both are accepted so a simulated trace written as CSV does not
// silently lose its torque column; a file with both is rejected as a repeated column.
// The ranges are generous physical bounds, far outside any car's operation; they keep
// an absurd value (1e300 rpm) from turning the diagnosis into inf and nan.
#define SPEED_RANGE    -DCT_MEASURED_MAX_SPEED_RPM, DCT_MEASURED_MAX_SPEED_RPM, "rpm"
#define PRESSURE_RANGE DCT_MEASURED_MIN_PRESSURE_BAR, DCT_MEASURED_MAX_PRESSURE_BAR, "bar"
static const column_spec column_specs[] = {
    {"time_s", NULL, offsetof(dct_measured, time_s), true, -DCT_MEASURED_MAX_TIME_S, DCT_MEASURED_MAX_TIME_S, "s"},
    {"engine_speed_rpm", NULL, offsetof(dct_measured, engine_speed_rpm), true, SPEED_RANGE},
    {"drum_speed_rpm", NULL, offsetof(dct_measured, drum_speed_rpm), true, SPEED_RANGE},
    {"odd_hub_speed_rpm", NULL, offsetof(dct_measured, odd_hub_speed_rpm), true, SPEED_RANGE},
    {"even_hub_speed_rpm", NULL, offsetof(dct_measured, even_hub_speed_rpm), true, SPEED_RANGE},
    {"odd_pressure_cmd_bar", NULL, offsetof(dct_measured, odd_pressure_cmd_bar), true, PRESSURE_RANGE},
    {"even_pressure_cmd_bar", NULL, offsetof(dct_measured, even_pressure_cmd_bar), true, PRESSURE_RANGE},
    {"output_shaft_speed_rpm", NULL, offsetof(dct_measured, output_shaft_speed_rpm), true, SPEED_RANGE},
    {"vehicle_speed_kmh", NULL, offsetof(dct_measured, vehicle_speed_kmh), true, -DCT_MEASURED_MAX_VEHICLE_SPEED_KMH,
     DCT_MEASURED_MAX_VEHICLE_SPEED_KMH, "km/h"},
    {"odd_pressure_bar", NULL, offsetof(dct_measured, odd_pressure_bar), false, PRESSURE_RANGE},
    {"even_pressure_bar", NULL, offsetof(dct_measured, even_pressure_bar), false, PRESSURE_RANGE},
    {"engine_torque_Nm", "engine_torque_nm", offsetof(dct_measured, engine_torque_nm), false,
     -DCT_MEASURED_MAX_TORQUE_NM, DCT_MEASURED_MAX_TORQUE_NM, "N m"},
};
#define COLUMN_COUNT (sizeof column_specs / sizeof column_specs[0])

static double **column_slot(dct_measured *m, size_t c)
{
    return (double **)(void *)((char *)m + column_specs[c].offset);
}

static const double *column_array(const dct_measured *m, size_t c)
{
    return *(double *const *)(const void *)((const char *)m + column_specs[c].offset);
}

/// Index in column_specs of a header name (len bytes, may hold NUL), or -1.
static int column_find(const char *name, size_t len)
{
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        const char *a = column_specs[c].alias;
        if ((strlen(column_specs[c].name) == len && memcmp(column_specs[c].name, name, len) == 0) ||
            (a != NULL && strlen(a) == len && memcmp(a, name, len) == 0)) {
            return (int)c;
        }
    }
    return -1;
}

const double *dct_measured_column(const dct_measured *measured, const char *name)
{
    if (measured == NULL || name == NULL) {
        return NULL;
    }
    int c = column_find(name, strlen(name));
    return c < 0 ? NULL : column_array(measured, (size_t)c);
}

void dct_measured_free(dct_measured *measured)
{
    if (measured == NULL) {
        return;
    }
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        free(*column_slot(measured, c));
    }
    free(measured->stage);
    free(measured->source_path);
    free(measured->sidecar_path);
    free(measured);
}

/* ------------------------------------------------------------------------------ */
/* Numbers                                                                         */
/* ------------------------------------------------------------------------------ */

typedef enum number_result {
    NUMBER_OK,
    NUMBER_EMPTY,
    NUMBER_NOT_FINITE, ///< NaN, Inf or beyond the range of double
    NUMBER_MALFORMED,
} number_result;

static bool equals_ci(const char *s, size_t len, const char *word)
{
    size_t n = strlen(word);
    if (len != n) {
        return false;
    }
    for (size_t i = 0; i < n; ++i) {
        char c = s[i];
        if (c >= 'A' && c <= 'Z') {
            c = (char)(c - 'A' + 'a');
        }
        if (c != word[i]) {
            return false;
        }
    }
    return true;
}

/// Parses s[0..len) (s[len] == '\0') as a whole decimal number (decimal.h's grammar),
/// naming nan/inf spellings as non-finite rather than malformed.
static number_result parse_decimal(const char *s, size_t len, double *out)
{
    if (len == 0) {
        return NUMBER_EMPTY;
    }
    size_t i = 0;
    if (s[i] == '+' || s[i] == '-') {
        ++i;
    }
    // nan, inf and infinity in any case, with a sign: named as non-finite, not malformed.
    const char *word = s + i;
    size_t word_len = len - i;
    if (equals_ci(word, word_len, "nan") || equals_ci(word, word_len, "inf") || equals_ci(word, word_len, "infinity") ||
        (word_len > 4 && equals_ci(word, 4, "nan(") && word[word_len - 1] == ')')) {
        return NUMBER_NOT_FINITE;
    }
    if (!dct_decimal_syntax_ok(s, len)) {
        return NUMBER_MALFORMED;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end != s + len) {
        return NUMBER_MALFORMED; // cannot happen after the grammar check; kept as a guard
    }
    // An underflow (ERANGE with a tiny result) is a valid, tiny number.
    if (!isfinite(v)) {
        return NUMBER_NOT_FINITE;
    }
    *out = v == 0.0 ? 0.0 : v; // -0 is read as 0: a signed zero would print as -0 downstream
    return NUMBER_OK;
}

/* ------------------------------------------------------------------------------ */
/* CSV lines and cells                                                             */
/* ------------------------------------------------------------------------------ */

typedef enum line_result {
    LINE_OK,
    LINE_EOF,
    LINE_TOO_LONG,
    LINE_IO_ERROR,
    LINE_NOMEM
} line_result;

typedef struct line_reader {
    FILE *fp;
    unsigned char chunk[CHUNK_BYTES];
    size_t chunk_len, chunk_pos;
    bool eof;
    char *line;     ///< current line, NUL-terminated, line end removed
    size_t len;     ///< bytes in line
    size_t cap;     ///< bytes allocated for line
    size_t line_no; ///< 1-based number of the current line
    int read_errno;
} line_reader;

/// Appends n bytes to the line, growing it up to the cap (one byte more for a CR
/// and one for the terminator).
static line_result line_append(line_reader *r, const unsigned char *src, size_t n)
{
    if (n > DCT_MEASURED_MAX_LINE_BYTES + 1 - r->len) {
        return LINE_TOO_LONG;
    }
    char *b = dct_grow(r->line, &r->cap, r->len + n + 1, 1, 256);
    if (b == NULL) {
        return LINE_NOMEM;
    }
    r->line = b;
    memcpy(r->line + r->len, src, n);
    r->len += n;
    return LINE_OK;
}

/// Reads the next line (LF or CRLF end, or the end of the file).
static line_result line_next(line_reader *r)
{
    r->len = 0;
    bool any = false;
    for (;;) {
        if (r->chunk_pos == r->chunk_len) {
            if (r->eof) {
                break;
            }
            size_t n = fread(r->chunk, 1, sizeof r->chunk, r->fp);
            if (n == 0) {
                if (ferror(r->fp)) {
                    r->read_errno = errno;
                    return LINE_IO_ERROR;
                }
                r->eof = true;
                break;
            }
            r->chunk_len = n;
            r->chunk_pos = 0;
        }
        const unsigned char *start = r->chunk + r->chunk_pos;
        size_t avail = r->chunk_len - r->chunk_pos;
        const unsigned char *nl = memchr(start, '\n', avail);
        size_t seg = nl != NULL ? (size_t)(nl - start) : avail;
        any = true;
        line_result lr = line_append(r, start, seg);
        if (lr != LINE_OK) {
            ++r->line_no;
            return lr;
        }
        r->chunk_pos += seg;
        if (nl != NULL) {
            ++r->chunk_pos;
            break;
        }
    }
    if (!any) {
        return LINE_EOF;
    }
    ++r->line_no;
    if (r->len > 0 && r->line[r->len - 1] == '\r') {
        --r->len;
    }
    if (r->len > DCT_MEASURED_MAX_LINE_BYTES) {
        return LINE_TOO_LONG;
    }
    if (r->cap == 0) { // an empty line at the very start: give it a buffer
        line_result lr = line_append(r, (const unsigned char *)"", 0);
        if (lr != LINE_OK) {
            return lr;
        }
    }
    r->line[r->len] = '\0';
    return LINE_OK;
}

typedef enum cell_result {
    CELL_OK,
    CELL_END,          ///< no more cells
    CELL_UNTERMINATED, ///< opening quote without a closing one
    CELL_AFTER_QUOTE,  ///< text between a closing quote and the comma
    CELL_BARE_QUOTE,   ///< a quote inside an unquoted cell
} cell_result;

/// Splits the cells of one line in place.
typedef struct cell_iter {
    char *p, *end;
    bool done;
} cell_iter;

static bool is_blank(char c)
{
    return c == ' ' || c == '\t';
}

/// The next cell: *cell points to it inside the line, NUL-terminated, *len bytes
/// (unquoted cells trimmed of spaces and tabs; quoted cells unescaped).
static cell_result cell_next(cell_iter *it, char **cell, size_t *len)
{
    if (it->done) {
        return CELL_END;
    }
    char *p = it->p;
    while (p < it->end && is_blank(*p)) {
        ++p;
    }
    if (p < it->end && *p == '"') {
        char *w = p, *q = p + 1;
        for (;;) {
            if (q >= it->end) {
                return CELL_UNTERMINATED;
            }
            if (*q == '"') {
                if (q + 1 < it->end && q[1] == '"') {
                    *w++ = '"';
                    q += 2;
                    continue;
                }
                ++q;
                break;
            }
            *w++ = *q++;
        }
        while (q < it->end && is_blank(*q)) {
            ++q;
        }
        if (q < it->end && *q != ',') {
            return CELL_AFTER_QUOTE;
        }
        it->done = q >= it->end;
        it->p = q + (it->done ? 0 : 1);
        *w = '\0'; // w <= position of the closing quote, already consumed
        *cell = p;
        *len = (size_t)(w - p);
        return CELL_OK;
    }
    char *q = p;
    while (q < it->end && *q != ',') {
        if (*q == '"') {
            return CELL_BARE_QUOTE;
        }
        ++q;
    }
    it->done = q >= it->end;
    it->p = q + (it->done ? 0 : 1);
    char *t = q;
    while (t > p && is_blank(t[-1])) {
        --t;
    }
    *t = '\0'; // at most the comma just passed, or the line terminator
    *cell = p;
    *len = (size_t)(t - p);
    return CELL_OK;
}

/* ------------------------------------------------------------------------------ */
/* CSV loader                                                                      */
/* ------------------------------------------------------------------------------ */

typedef struct csv_state {
    const char *path;
    errbuf *e;
    line_reader *r;
    dct_measured *m;
    int *map;          ///< header cell -> column_specs index, or -1
    size_t cell_count; ///< cells of the header
    size_t capacity;   ///< samples allocated in every present column
} csv_state;

/// "column 'time_s' (cell 3)" or "cell 7" for messages.
static const char *describe_cell(const csv_state *cs, size_t k, char *out, size_t cap)
{
    if (k < cs->cell_count && cs->map[k] >= 0) {
        snprintf(out, cap, "column '%s' (cell %zu)", column_specs[cs->map[k]].name, k + 1);
    } else {
        snprintf(out, cap, "cell %zu", k + 1);
    }
    return out;
}

static dct_status cell_error(const csv_state *cs, cell_result cr, size_t k)
{
    char where[96];
    describe_cell(cs, k, where, sizeof where);
    switch (cr) {
    case CELL_UNTERMINATED:
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "%s: unterminated quote: expected a closing '\"' on the same line", where);
    case CELL_AFTER_QUOTE:
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "%s: text after the closing quote: expected ',' or the end of the line", where);
    case CELL_BARE_QUOTE:
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "%s: '\"' inside an unquoted cell: expected the whole cell quoted, with \"\" for a quote",
                             where);
    case CELL_OK:
    case CELL_END:
        break;
    }
    return DCT_OK;
}

static dct_status line_error(const csv_state *cs, line_result lr)
{
    switch (lr) {
    case LINE_TOO_LONG:
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "line longer than %zu bytes: expected a CSV line of a measured shift",
                             DCT_MEASURED_MAX_LINE_BYTES);
    case LINE_IO_ERROR:
        return measured_fail(cs->e, DCT_ERR_IO, cs->path, 0, "read error: %s: expected a readable CSV file",
                             strerror(cs->r->read_errno));
    case LINE_NOMEM:
        return measured_fail(cs->e, DCT_ERR_NOMEM, cs->path, cs->r->line_no, "out of memory");
    case LINE_OK:
    case LINE_EOF:
        break;
    }
    return DCT_OK;
}

/// A CR left inside a line (a lone CR, or CR CR LF) means a line end the reader does
/// not support; found here, not as a confusing bad number later.
static dct_status check_stray_cr(const csv_state *cs)
{
    const char *cr = memchr(cs->r->line, '\r', cs->r->len);
    if (cr != NULL) {
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "carriage return at byte %zu inside the line: expected LF or CRLF line ends",
                             (size_t)(cr - cs->r->line) + 1);
    }
    return DCT_OK;
}

static dct_status parse_header(csv_state *cs)
{
    line_reader *r = cs->r;
    line_result lr = line_next(r);
    if (lr == LINE_EOF) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 0,
                             "empty file: expected a header row and at least %d samples", DCT_MEASURED_MIN_SAMPLES);
    }
    if (lr != LINE_OK) {
        return line_error(cs, lr);
    }
    char *text = r->line;
    size_t len = r->len;
    if (len >= 3 && memcmp(text, "\xef\xbb\xbf", 3) == 0) {
        text += 3; // UTF-8 byte order mark, as spreadsheet exports write
        len -= 3;
    }
    dct_status st = check_stray_cr(cs);
    if (st != DCT_OK) {
        return st;
    }
    if (len == 0) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 1, "empty header line: expected the column names");
    }
    size_t header_cell[COLUMN_COUNT] = {0}; // 1-based cell of each column, 0 = absent
    size_t map_cap = 0;
    cell_iter it = {.p = text, .end = text + len, .done = false};
    for (size_t k = 0;; ++k) {
        char *cell = NULL;
        size_t cell_len = 0;
        cell_result cr = cell_next(&it, &cell, &cell_len);
        if (cr == CELL_END) {
            break;
        }
        if (cr != CELL_OK) {
            return cell_error(cs, cr, k);
        }
        int *mp = dct_grow(cs->map, &map_cap, k + 1, sizeof *mp, 32);
        if (mp == NULL) {
            return measured_fail(cs->e, DCT_ERR_NOMEM, cs->path, 1, "out of memory");
        }
        cs->map = mp;
        int c = column_find(cell, cell_len);
        cs->map[k] = c;
        cs->cell_count = k + 1;
        if (c < 0) {
            continue;
        }
        if (header_cell[c] != 0) {
            return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 1,
                                 "column '%s' appears twice (cells %zu and %zu): expected each column once",
                                 column_specs[c].name, header_cell[c], k + 1);
        }
        header_cell[c] = k + 1;
    }
    char missing[512] = "";
    size_t missing_count = 0, used = 0;
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        if (column_specs[c].required && header_cell[c] == 0) {
            int n = snprintf(missing + used, sizeof missing - used, "%s'%s'", missing_count > 0 ? ", " : "",
                             column_specs[c].name);
            used += n > 0 ? (size_t)n : 0;
            ++missing_count;
        }
    }
    if (missing_count > 0) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 1,
                             "missing column%s %s: expected a header with time_s, engine_speed_rpm, drum_speed_rpm, "
                             "odd_hub_speed_rpm, even_hub_speed_rpm, odd_pressure_cmd_bar, even_pressure_cmd_bar, "
                             "output_shaft_speed_rpm and vehicle_speed_kmh (any order; other columns are ignored)",
                             missing_count > 1 ? "s" : "", missing);
    }
    cs->capacity = FIRST_CAPACITY;
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        if (header_cell[c] != 0) {
            double *a = malloc(cs->capacity * sizeof *a);
            if (a == NULL) {
                return measured_fail(cs->e, DCT_ERR_NOMEM, cs->path, 1, "out of memory");
            }
            *column_slot(cs->m, c) = a;
        }
    }
    return DCT_OK;
}

/// Makes room for one more sample in every present column.
static dct_status grow_columns(csv_state *cs)
{
    if (cs->m->sample_count == DCT_MEASURED_MAX_SAMPLES) {
        return measured_fail(
            cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
            "more than %zu samples: expected at most %zu (docs/measured-format.md; the diagnosis replays "
            "only the shift window of a recording)",
            (size_t)DCT_MEASURED_MAX_SAMPLES, (size_t)DCT_MEASURED_MAX_SAMPLES);
    }
    // Every present column has the same capacity: each grows from a copy of it.
    size_t cap = cs->capacity;
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        double **slot = column_slot(cs->m, c);
        if (*slot != NULL) {
            cap = cs->capacity;
            double *a = dct_grow(*slot, &cap, cs->m->sample_count + 1, sizeof *a, FIRST_CAPACITY);
            if (a == NULL) {
                return measured_fail(cs->e, DCT_ERR_NOMEM, cs->path, cs->r->line_no, "out of memory");
            }
            *slot = a;
        }
    }
    cs->capacity = cap;
    return DCT_OK;
}

static dct_status parse_row(csv_state *cs)
{
    dct_measured *m = cs->m;
    dct_status st = check_stray_cr(cs);
    if (st == DCT_OK) {
        st = grow_columns(cs);
    }
    if (st != DCT_OK) {
        return st;
    }
    const size_t n = m->sample_count;
    cell_iter it = {.p = cs->r->line, .end = cs->r->line + cs->r->len, .done = false};
    size_t k = 0;
    for (;; ++k) {
        char *cell = NULL;
        size_t len = 0;
        cell_result cr = cell_next(&it, &cell, &len);
        if (cr == CELL_END) {
            break;
        }
        if (k >= cs->cell_count) {
            return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                                 "more than %zu cells: expected %zu cells, as many as the header", cs->cell_count,
                                 cs->cell_count);
        }
        if (cr != CELL_OK) {
            return cell_error(cs, cr, k);
        }
        int c = cs->map[k];
        if (c < 0) {
            continue; // an ignored column: its cells may hold anything
        }
        char shown[SHOWN_CAP];
        double v = 0.0;
        switch (parse_decimal(cell, len, &v)) {
        case NUMBER_OK:
            if (!(v >= column_specs[c].min && v <= column_specs[c].max)) {
                return measured_fail(
                    cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
                    "column '%s' (cell %zu): value '%s': expected a value in [%g, %g] %s (the channel's "
                    "physical range)",
                    column_specs[c].name, k + 1, show(shown, cell, len), column_specs[c].min, column_specs[c].max,
                    column_specs[c].unit);
            }
            (*column_slot(m, (size_t)c))[n] = v;
            break;
        case NUMBER_EMPTY:
            return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
                                 "column '%s' (cell %zu): empty cell: expected a number", column_specs[c].name, k + 1);
        case NUMBER_NOT_FINITE:
            return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
                                 "column '%s' (cell %zu): value '%s': expected a finite number", column_specs[c].name,
                                 k + 1, show(shown, cell, len));
        case NUMBER_MALFORMED:
            return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                                 "column '%s' (cell %zu): value '%s': expected a decimal number", column_specs[c].name,
                                 k + 1, show(shown, cell, len));
        }
    }
    if (k < cs->cell_count) {
        return measured_fail(cs->e, DCT_ERR_PARSE, cs->path, cs->r->line_no,
                             "%zu cell%s: expected %zu cells, as many as the header (truncated line?)", k,
                             k == 1 ? "" : "s", cs->cell_count);
    }
    if (n > 0) {
        const double t = m->time_s[n], prev = m->time_s[n - 1];
        char a[NUM_CAP], b[NUM_CAP];
        if (t == prev) {
            return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
                                 "column 'time_s': time %s s repeats the time of line %zu (%s s): expected strictly "
                                 "increasing times (a duplicated sample?)",
                                 measured_fmt_num(a, t), cs->r->line_no - 1, measured_fmt_num(b, prev));
        }
        if (t < prev) {
            return measured_fail(
                cs->e, DCT_ERR_VALUE, cs->path, cs->r->line_no,
                "column 'time_s': time %s s is before %s s of line %zu: expected strictly increasing times",
                measured_fmt_num(a, t), measured_fmt_num(b, prev), cs->r->line_no - 1);
        }
    }
    m->sample_count = n + 1;
    return DCT_OK;
}

static int compare_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/// Sample count, uniform step and rate range, once every row is in.
static dct_status check_time_axis(csv_state *cs)
{
    dct_measured *m = cs->m;
    const size_t n = m->sample_count;
    if (n == 0) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 0,
                             "header only, no data rows: expected at least %d samples", DCT_MEASURED_MIN_SAMPLES);
    }
    if (n < DCT_MEASURED_MIN_SAMPLES) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 0,
                             "only %zu sample%s (lines 2 to %zu): expected at least %d", n, n == 1 ? "" : "s", n + 1,
                             DCT_MEASURED_MIN_SAMPLES);
    }
    // The reference step is the median, as in the sensor view (sensor.h): one odd step
    // (a dropped or an extra sample) is then blamed on its own line, where a mean
    // pulled by it would blame the first line instead.
    const double *t = m->time_s;
    double *steps = malloc((n - 1) * sizeof *steps);
    if (steps == NULL) {
        return measured_fail(cs->e, DCT_ERR_NOMEM, cs->path, 0, "out of memory");
    }
    for (size_t i = 1; i < n; ++i) {
        steps[i - 1] = t[i] - t[i - 1];
    }
    qsort(steps, n - 1, sizeof *steps, compare_double);
    const double median = (n - 1) % 2 == 1 ? steps[(n - 1) / 2] : 0.5 * (steps[(n - 1) / 2 - 1] + steps[(n - 1) / 2]);
    free(steps);
    char b[NUM_CAP], c[NUM_CAP];
    for (size_t i = 1; i < n; ++i) {
        const double step = t[i] - t[i - 1];
        // Written to be true for NaN too (an overflowing difference of huge times).
        if (!(fabs(step - median) <= DCT_MEASURED_RATE_TOLERANCE * median)) {
            return measured_fail(
                cs->e, DCT_ERR_VALUE, cs->path, i + 2,
                "column 'time_s': step %.6g s (from %s s on line %zu to %s s) differs from the median step "
                "%.6g s by %.3g %%: expected a uniform sample rate (every step within %g %% of the median)",
                step, measured_fmt_num(b, t[i - 1]), i + 1, measured_fmt_num(c, t[i]), median,
                100.0 * fabs(step - median) / median, 100.0 * DCT_MEASURED_RATE_TOLERANCE);
        }
    }
    const double span = t[n - 1] - t[0];
    m->sample_rate_hz = (double)(n - 1) / span;
    // The limits are inclusive: a rate that is one by its printed times (0.02 s steps, 50 Hz)
    // passes whatever the binary rounding of their sum (1e-9 relative).
    const double slack = 1.0 + 1e-9;
    if (!(m->sample_rate_hz * slack >= DCT_MEASURED_MIN_RATE_HZ &&
          m->sample_rate_hz <= DCT_MEASURED_MAX_RATE_HZ * slack)) {
        return measured_fail(cs->e, DCT_ERR_VALUE, cs->path, 0,
                             "sample rate %.6g Hz (mean step %.6g s): expected %g Hz to %g Hz", m->sample_rate_hz,
                             span / (double)(n - 1), DCT_MEASURED_MIN_RATE_HZ, DCT_MEASURED_MAX_RATE_HZ);
    }
    return DCT_OK;
}

static dct_status read_csv(FILE *fp, dct_measured *m, errbuf *e)
{
    // malloc, not calloc: the 64 KiB chunk needs no zeroing, the other fields are set here.
    line_reader *r = malloc(sizeof *r);
    if (r == NULL) {
        return measured_fail(e, DCT_ERR_NOMEM, m->source_path, 0, "out of memory");
    }
    r->fp = fp;
    r->chunk_len = r->chunk_pos = 0;
    r->eof = false;
    r->line = NULL;
    r->len = r->cap = 0;
    r->line_no = 0;
    r->read_errno = 0;
    csv_state cs = {.path = m->source_path, .e = e, .r = r, .m = m};
    dct_status st = parse_header(&cs);
    size_t blank_line = 0; // first empty line after the data, 0 = none yet
    while (st == DCT_OK) {
        line_result lr = line_next(r);
        if (lr == LINE_EOF) {
            break;
        }
        if (lr != LINE_OK) {
            st = line_error(&cs, lr);
            break;
        }
        if (r->len == 0) {
            if (blank_line == 0) {
                blank_line = r->line_no;
            }
            continue;
        }
        if (blank_line != 0) {
            // Empty lines are allowed only at the end, so sample i is always on line i + 2.
            st = measured_fail(e, DCT_ERR_PARSE, cs.path, blank_line,
                               "empty line before more data on line %zu: expected no empty line inside the data",
                               r->line_no);
            break;
        }
        st = parse_row(&cs);
    }
    if (st == DCT_OK) {
        st = check_time_axis(&cs);
    }
    free(cs.map);
    free(r->line);
    free(r);
    return st;
}

/* ------------------------------------------------------------------------------ */
/* Public API                                                                      */
/* ------------------------------------------------------------------------------ */

dct_status dct_measured_load(const char *csv_path, dct_measured **out, char *err, size_t err_size)
{
    assert(csv_path != NULL && out != NULL);
    *out = NULL;
    errbuf e = {.buf = err, .size = err_size};
    if (err != NULL && err_size > 0) {
        err[0] = '\0';
    }
    dct_measured *m = calloc(1, sizeof *m);
    if (m == NULL) {
        return measured_fail(&e, DCT_ERR_NOMEM, csv_path, 0, "out of memory");
    }
    m->source_path = measured_dup_string(csv_path);
    m->sidecar_path = dct_measured_sidecar_path(csv_path);
    if (m->source_path == NULL || m->sidecar_path == NULL) {
        dct_measured_free(m);
        return measured_fail(&e, DCT_ERR_NOMEM, csv_path, 0, "out of memory");
    }
    FILE *fp = fopen(csv_path, "rb");
    if (fp == NULL) {
        int en = errno;
        dct_measured_free(m);
        return measured_fail(&e, DCT_ERR_IO, csv_path, 0, "cannot open: %s: expected a readable measured-shift CSV",
                             strerror(en));
    }
    // The sidecar first: it is small, and a missing one is the likelier mistake.
    dct_status st = dct_measured_read_sidecar(m, &e);
    if (st == DCT_OK) {
        st = read_csv(fp, m, &e);
    }
    fclose(fp);
    if (st == DCT_OK) {
        const double t0 = m->time_s[0], t1 = m->time_s[m->sample_count - 1];
        if (!(m->shift_command_s >= t0 && m->shift_command_s <= t1)) {
            char a[NUM_CAP], b[NUM_CAP], c[NUM_CAP];
            st = measured_fail(
                &e, DCT_ERR_VALUE, m->sidecar_path, 0,
                "key 'shift_command_s': value %s: expected a time inside the recorded span [%s, %s] s of %s",
                measured_fmt_num(a, m->shift_command_s), measured_fmt_num(b, t0), measured_fmt_num(c, t1),
                m->source_path);
        }
    }
    if (st != DCT_OK) {
        dct_measured_free(m);
        return st;
    }
    // Give back the growth slack: a loaded shift never grows again.
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        double **slot = column_slot(m, c);
        if (*slot != NULL) {
            double *a = realloc(*slot, m->sample_count * sizeof *a);
            if (a != NULL) {
                *slot = a;
            }
        }
    }
    *out = m;
    return DCT_OK;
}

dct_status dct_measured_window(const dct_measured *measured, double from_s, double to_s, dct_measured **out)
{
    assert(measured != NULL && out != NULL);
    *out = NULL;
    const dct_measured *m = measured;
    size_t first = 0, end = m->sample_count;
    while (first < end && m->time_s[first] < from_s) {
        ++first;
    }
    while (end > first && m->time_s[end - 1] > to_s) {
        --end;
    }
    const size_t n = end - first;
    if (n < DCT_MEASURED_MIN_SAMPLES ||
        !(m->shift_command_s >= m->time_s[first] && m->shift_command_s <= m->time_s[end - 1])) {
        return DCT_ERR_VALUE;
    }
    dct_measured *w = calloc(1, sizeof *w);
    if (w == NULL) {
        return DCT_ERR_NOMEM;
    }
    *w = *m; // the scalars; every owned pointer is replaced below
    w->sample_count = n;
    w->stage = m->stage ? measured_dup_string(m->stage) : NULL; // no stage given: none in the window either
    w->source_path = measured_dup_string(m->source_path);
    w->sidecar_path = measured_dup_string(m->sidecar_path);
    bool ok = (w->stage != NULL || m->stage == NULL) && w->source_path != NULL && w->sidecar_path != NULL;
    for (size_t c = 0; c < COLUMN_COUNT; ++c) {
        const double *src = column_array(m, c);
        double **slot = column_slot(w, c);
        *slot = NULL; // not the source's array: every slot is set before anything can fail
        if (src != NULL && ok) {
            *slot = malloc(n * sizeof **slot);
            ok = *slot != NULL;
            if (ok) {
                memcpy(*slot, src + first, n * sizeof **slot);
            }
        }
    }
    if (!ok) {
        dct_measured_free(w); // every slot is NULL or this copy's own
        return DCT_ERR_NOMEM;
    }
    w->sample_rate_hz = (double)(n - 1) / (w->time_s[n - 1] - w->time_s[0]);
    *out = w;
    return DCT_OK;
}

/* ---- the same shift twice (dct_measured_same_shift) ---- */

/// The unit of the last decimal digit that `v` was written with, as far as the parsed double
/// tells: 10^-d for the smallest d (0..22) with v the double nearest a whole number of 10^-d
/// (strtod's result for that many decimals); a number printed with every digit gets a few
/// units of its last bit.
static double written_unit(double v)
{
    double scale = 1.0; // 10^d, exact up to 10^22
    for (int d = 0; d <= 22; ++d, scale *= 10.0) {
        const double whole = v * scale;
        if (fabs(whole) >= 9007199254740992.0) { // 2^53: no longer a whole number held exactly
            break;
        }
        if (nearbyint(whole) / scale == v) {
            return 1.0 / scale;
        }
    }
    return 4.0 * DBL_EPSILON * fabs(v);
}

/// Two written numbers agree when they are within one unit of the last digit of each of
/// them: a copy rounded or cut to fewer digits still agrees with the original.
static bool written_agree(double a, double b)
{
    return fabs(a - b) <= written_unit(a) + written_unit(b);
}

/// Sample i of s and j of l at the same time after their shift commands.
static bool same_time_after_command(const dct_measured *s, size_t i, const dct_measured *l, size_t j)
{
    const double gap = (s->time_s[i] - s->shift_command_s) - (l->time_s[j] - l->shift_command_s);
    return fabs(gap) <= written_unit(s->time_s[i]) + written_unit(s->shift_command_s) + written_unit(l->time_s[j]) +
                            written_unit(l->shift_command_s);
}

/// Two sidecars' stages agree: the same name, or one gives none (it is then replayed at the
/// stage identify finds, which may be the other's).
static bool same_stage(const char *a, const char *b)
{
    return a && b ? strcmp(a, b) == 0 : true;
}

bool dct_measured_same_shift(const dct_measured *a, const dct_measured *b, char *how, size_t how_size)
{
    assert(a != NULL && b != NULL);
    if (!same_stage(a->stage, b->stage) || !written_agree(a->rise_rate_bar_per_s, b->rise_rate_bar_per_s) ||
        !written_agree(a->max_pressure_bar, b->max_pressure_bar)) {
        return false;
    }
    // s (short) must lie inside l (long), aligned on the shift command.
    const dct_measured *s = a->sample_count <= b->sample_count ? a : b, *l = s == a ? b : a;
    const double step = (l->time_s[l->sample_count - 1] - l->time_s[0]) / (double)(l->sample_count - 1);
    const double lag = (s->time_s[0] - s->shift_command_s) - (l->time_s[0] - l->shift_command_s);
    const double first = nearbyint(lag / step);
    if (!(first >= 0.0 && first + (double)s->sample_count <= (double)l->sample_count)) {
        return false;
    }
    const size_t offset = (size_t)first;
    for (size_t i = 0; i < s->sample_count; ++i) {
        if (!same_time_after_command(s, i, l, offset + i)) {
            return false;
        }
    }
    for (size_t c = 1; c < COLUMN_COUNT; ++c) { // column 0 is the time, compared above
        const double *sv = column_array(s, c), *lv = column_array(l, c);
        for (size_t i = 0; sv != NULL && lv != NULL && i < s->sample_count; ++i) {
            if (!written_agree(sv[i], lv[offset + i])) {
                return false;
            }
        }
    }
    if (how != NULL && how_size > 0) {
        char moved[600] = "";
        if (!written_agree(a->shift_command_s, b->shift_command_s)) {
            snprintf(moved, sizeof moved, ", the times of %s offset by %+.9g s", b->source_path,
                     b->shift_command_s - a->shift_command_s);
        }
        if (s->sample_count == l->sample_count) {
            snprintf(how, how_size, "the same %zu samples%s", s->sample_count, moved);
        } else {
            snprintf(how, how_size, "the %zu samples of %s are samples %zu to %zu of the %zu of %s%s", s->sample_count,
                     s->source_path, offset + 1, offset + s->sample_count, l->sample_count, l->source_path, moved);
        }
    }
    return true;
}
