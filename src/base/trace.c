// SPDX-License-Identifier: MIT
/// Simulation trace: a growable row-major buffer of named columns, and its CSV writer.
#include "dctcal/trace.h"

#include "base/fmt_g9.h"
#include "base/grow.h"
#include "dctcal/fsutil.h"

#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum {
    TRACE_MIN_CAPACITY = 16
};

dct_trace *dct_trace_create(size_t column_count, const char *const *names, size_t capacity_hint)
{
    assert(column_count == 0 || names != NULL);
    dct_trace *trace = calloc(1, sizeof *trace);
    if (trace == NULL) {
        return NULL;
    }
    trace->column_count = column_count;
    trace->names = calloc(column_count > 0 ? column_count : 1, sizeof *trace->names);
    if (trace->names == NULL) {
        dct_trace_destroy(trace);
        return NULL;
    }
    for (size_t c = 0; c < column_count; ++c) {
        assert(names[c] != NULL);
        size_t len = strlen(names[c]);
        trace->names[c] = malloc(len + 1);
        if (trace->names[c] == NULL) {
            dct_trace_destroy(trace);
            return NULL;
        }
        memcpy(trace->names[c], names[c], len + 1);
    }
    size_t capacity = capacity_hint > TRACE_MIN_CAPACITY ? capacity_hint : TRACE_MIN_CAPACITY;
    size_t width = column_count > 0 ? column_count : 1;
    if (capacity > SIZE_MAX / sizeof(double) / width) {
        dct_trace_destroy(trace);
        return NULL;
    }
    trace->values = malloc(capacity * width * sizeof(double));
    if (trace->values == NULL) {
        dct_trace_destroy(trace);
        return NULL;
    }
    trace->capacity = capacity;
    return trace;
}

void dct_trace_destroy(dct_trace *trace)
{
    if (trace == NULL) {
        return;
    }
    if (trace->names != NULL) {
        for (size_t c = 0; c < trace->column_count; ++c) {
            free(trace->names[c]);
        }
    }
    free(trace->names);
    free(trace->values);
    free(trace);
}

dct_status dct_trace_append(dct_trace *trace, const double *row)
{
    assert(trace != NULL);
    assert(trace->column_count == 0 || row != NULL);
    size_t width = trace->column_count > 0 ? trace->column_count : 1;
    /* The simulator sizes the buffer up front, so this only grows traces built incrementally. */
    double *values = dct_grow(trace->values, &trace->capacity, trace->row_count + 1, width * sizeof *values, 1);
    if (values == NULL) {
        return DCT_ERR_NOMEM;
    }
    trace->values = values;
    if (trace->column_count > 0) {
        memcpy(trace->values + trace->row_count * trace->column_count, row, trace->column_count * sizeof(double));
    }
    trace->row_count++;
    return DCT_OK;
}

int dct_trace_column(const dct_trace *trace, const char *name)
{
    assert(trace != NULL);
    if (name == NULL) {
        return -1;
    }
    for (size_t c = 0; c < trace->column_count; ++c) {
        if (strcmp(trace->names[c], name) == 0) {
            return c <= (size_t)INT_MAX ? (int)c : -1;
        }
    }
    return -1;
}

double dct_trace_at(const dct_trace *trace, size_t row, size_t column)
{
    assert(trace != NULL);
    assert(row < trace->row_count);
    assert(column < trace->column_count);
    return trace->values[row * trace->column_count + column];
}

/* ---- CSV ---------------------------------------------------------------- */

/// Writes one header field, quoted per RFC 4180 only when it needs it.
static int csv_write_name(FILE *f, const char *name)
{
    if (strpbrk(name, ",\"\r\n") == NULL) {
        return fputs(name, f) < 0 ? -1 : 0;
    }
    if (fputc('"', f) == EOF) {
        return -1;
    }
    for (const char *p = name; *p != '\0'; ++p) {
        if (*p == '"' && fputc('"', f) == EOF) {
            return -1;
        }
        if (fputc(*p, f) == EOF) {
            return -1;
        }
    }
    return fputc('"', f) == EOF ? -1 : 0;
}

static int csv_emit(FILE *f, const dct_trace *trace)
{
    for (size_t c = 0; c < trace->column_count; ++c) {
        if (c > 0 && fputc(',', f) == EOF) {
            return -1;
        }
        if (csv_write_name(f, trace->names[c]) != 0) {
            return -1;
        }
    }
    if (fputc('\n', f) == EOF) {
        return -1;
    }
    // One line at a time in "%.9g" (dct_format_g9: printf's bytes without printf's cost).
    char *line = malloc(trace->column_count * DCT_FMT_G9_MAX + 2);
    if (line == NULL) {
        return -1;
    }
    int rc = 0;
    for (size_t r = 0; r < trace->row_count && rc == 0; ++r) {
        const double *row = trace->values + r * trace->column_count;
        size_t n = 0;
        for (size_t c = 0; c < trace->column_count; ++c) {
            if (c > 0) line[n++] = ',';
            n += dct_format_g9(row[c], line + n);
        }
        line[n++] = '\n';
        if (fwrite(line, 1, n, f) != n) {
            rc = -1;
        }
    }
    free(line);
    return rc;
}

dct_status dct_trace_write_csv(const dct_trace *trace, const char *path)
{
    assert(trace != NULL);
    if (path == NULL || path[0] == '\0') {
        return DCT_ERR_IO;
    }
    // A temporary file beside the target, renamed only when complete (dctcal/fsutil.h):
    // a reader sees the old file or the whole new one, never a partial write.
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        return DCT_ERR_IO;
    }
    if (csv_emit(f.fp, trace) != 0) {
        dct_atomic_abort(&f);
        return DCT_ERR_IO;
    }
    return dct_atomic_commit(&f);
}

double dct_trace_interp(const dct_trace *tr, size_t col, double t)
{
    size_t lo = 0, hi = tr->row_count - 1;
    if (t <= dct_trace_at(tr, 0, 0)) return dct_trace_at(tr, 0, col);
    if (t >= dct_trace_at(tr, hi, 0)) return dct_trace_at(tr, hi, col);
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (dct_trace_at(tr, mid, 0) <= t)
            lo = mid;
        else
            hi = mid;
    }
    double t0 = dct_trace_at(tr, lo, 0), t1 = dct_trace_at(tr, hi, 0);
    double y0 = dct_trace_at(tr, lo, col), y1 = dct_trace_at(tr, hi, col);
    return t1 > t0 ? y0 + (y1 - y0) * (t - t0) / (t1 - t0) : y1;
}
