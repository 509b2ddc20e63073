// SPDX-License-Identifier: MIT
/// Private: what the parts of the tables module share (src/tables/): the report sink, the
/// number format, the hygiene checker's callback, the label map in effect and the text
/// escapes. check.c runs the hygiene check, tables.c writes CSV and JSON and the atomic
/// files, ecu.c writes DCM and CDFX.
#ifndef DCTCAL_TABLES_IMPL_H
#define DCTCAL_TABLES_IMPL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "dctcal/labelmap.h"
#include "dctcal/tables.h"

#include "base/printf_check.h"

enum {
    DCT_TABLES_MAX_AXIS_POINTS = 1000, ///< points per axis the emitters take (the label map's cap too)
    NUM_BUF = 48,
    LABEL_BUF = DCT_LABELMAP_NAME_MAX + 1
};

/// A bounded text sink: appends, never overflows, always NUL-terminated.
typedef struct report_buf {
    char *buf;
    size_t size;
    size_t len;
} report_buf;

report_buf dct_tables_report_init(char *buf, size_t size);
DCT_PRINTF(2, 3)
void dct_tables_report_printf(report_buf *r, const char *fmt, ...);

/// Every number in every file goes through here, so the four files agree digit for
/// digit: %.10g, plus ".0" when %g printed an integer, so DCM tools read a real.
const char *dct_tables_fmt_num(char buf[NUM_BUF], double v);

typedef enum severity {
    SEV_ERROR,
    SEV_WARNING
} severity;

/// Receives each finding; the text has no "error:" prefix and no newline.
typedef void (*finding_fn)(void *ctx, severity sev, const char *text);

/// Runs the whole hygiene check, calling emit for each finding; returns the error count
/// and adds the warnings to *warnings (may be NULL).
unsigned dct_tables_run_check(const dct_tables *t, finding_fn emit, void *ctx, unsigned *warnings);

/// The label map in effect: t->labels, or the default map of t's prefix.
void dct_tables_labels(const dct_tables *t, dct_labelmap *out);

/// The calibration-name prefix in effect (DCT_TABLES_DEFAULT_PREFIX when none is set).
const char *dct_tables_prefix(const dct_tables *t);

/// s, or fallback when s is NULL.
const char *dct_tables_str_or(const char *s, const char *fallback);

/// XML character data: the five entities escaped, control characters -> space, invalid
/// UTF-8 -> '?'.
void dct_tables_xml_text(FILE *f, const char *s);
/// Printable-ASCII form of free text for DCM lines and XML comments (docs/tables.md).
void dct_tables_ascii_text(FILE *f, const char *s, bool in_quotes, bool xml_comment);

/// The two calibration variables.
typedef enum variable {
    VAR_RISE_RATE,
    VAR_MAX_PRESSURE,
    VAR_COUNT
} variable;

typedef struct variable_info {
    const char *column; ///< CSV/JSON column
    const char *unit;   ///< the unit dctcal computes it in
    const char *what;   ///< LANGNAME / LONG-NAME
    dct_labelmap_output_id map_output, stage_output;
} variable_info;

extern const variable_info dct_tables_variables[VAR_COUNT];

double dct_tables_value(const dct_tables_row *row, variable v);
void dct_tables_bounds_of(const dct_tables_row *row, variable v, double *lo, double *hi);
/// The value DCM and CDFX hold: rounded to the output's resolution, one step inward where the
/// rounding would cross the row's bound (the reserve is a hard constraint).
double dct_tables_written_value(const dct_labelmap_output *out, const dct_tables_row *row, variable v);

/// Writes one file's text; false when it could not be made (memory ran out).
typedef bool (*body_fn)(FILE *f, const dct_tables *t);

bool dct_tables_dcm_body(FILE *f, const dct_tables *t);
bool dct_tables_cdfx_body(FILE *f, const dct_tables *t);

/// The stage row s of level l, and the life row i of level l.
static inline const dct_tables_row *stage_row(const dct_tables *t, size_t l, size_t s)
{
    return &t->stage_rows[l * t->stage_count + s];
}
static inline const dct_tables_row *life_row(const dct_tables *t, size_t l, size_t i)
{
    return &t->life_rows[l * t->life_count + i];
}

#endif
