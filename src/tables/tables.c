// SPDX-License-Identifier: MIT
/// Calibration tables: the shared helpers, the atomic writes, and the CSV and JSON emitters
/// (formats in docs/tables.md). The check is in check.c, DCM and CDFX in ecu.c.
#include "dctcal/tables.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "dctcal/fsutil.h"

#include "base/json.h"
#include "base/utf8.h"
#include "tables/tables_impl.h"

dct_tables dct_tables_default(void)
{
    dct_tables t;
    memset(&t, 0, sizeof t);
    return t;
}

/* ---- report text ------------------------------------------------------- */

report_buf dct_tables_report_init(char *buf, size_t size)
{
    report_buf r = {buf, buf ? size : 0, 0};
    if (r.size > 0) {
        r.buf[0] = '\0';
    }
    return r;
}

void dct_tables_report_printf(report_buf *r, const char *fmt, ...)
{
    if (r->size == 0 || r->len + 1 >= r->size) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(r->buf + r->len, r->size - r->len, fmt, ap);
    va_end(ap);
    if (n < 0) {
        r->buf[r->len] = '\0';
        return;
    }
    size_t room = r->size - r->len - 1;
    r->len += (size_t)n < room ? (size_t)n : room;
}

/* ---- numbers, names, variables ----------------------------------------- */

const char *dct_tables_fmt_num(char buf[NUM_BUF], double v)
{
    snprintf(buf, NUM_BUF, "%.*g", DCT_TABLES_SIGNIFICANT_DIGITS, v);
    if (isfinite(v) && strpbrk(buf, ".eE") == NULL) {
        strcat(buf, ".0");
    }
    return buf;
}

const char *dct_tables_prefix(const dct_tables *t)
{
    return (t->label_prefix && t->label_prefix[0]) ? t->label_prefix : DCT_TABLES_DEFAULT_PREFIX;
}

const char *dct_tables_str_or(const char *s, const char *fallback)
{
    return s ? s : fallback;
}

void dct_tables_labels(const dct_tables *t, dct_labelmap *out)
{
    if (t->labels) {
        *out = *t->labels;
    } else {
        dct_labelmap_default(dct_tables_prefix(t), out);
    }
}

const variable_info dct_tables_variables[VAR_COUNT] = {
    {"rise_rate_bar_per_s", "bar/s", "On-coming clutch pressure rise rate", DCT_LABELMAP_RISE_RATE_MAP,
     DCT_LABELMAP_RISE_RATE_STAGE_CURVE},
    {"max_pressure_bar", "bar", "On-coming clutch maximum pressure", DCT_LABELMAP_MAX_PRESSURE_MAP,
     DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE},
};

double dct_tables_value(const dct_tables_row *row, variable v)
{
    return v == VAR_RISE_RATE ? row->rise_rate_bar_per_s : row->max_pressure_bar;
}

void dct_tables_bounds_of(const dct_tables_row *row, variable v, double *lo, double *hi)
{
    if (v == VAR_RISE_RATE) {
        *lo = row->bounds.rise_rate_min_bar_per_s;
        *hi = row->bounds.rise_rate_max_bar_per_s;
    } else {
        *lo = row->bounds.max_pressure_min_bar;
        *hi = row->bounds.max_pressure_max_bar;
    }
}

double dct_tables_written_value(const dct_labelmap_output *out, const dct_tables_row *row, variable v)
{
    double lo, hi;
    dct_tables_bounds_of(row, v, &lo, &hi);
    return dct_labelmap_stored(out->resolution, dct_tables_value(row, v), lo, hi);
}

/* ---- the check's public face ------------------------------------------- */

static void report_finding(void *ctx, severity sev, const char *text)
{
    dct_tables_report_printf((report_buf *)ctx, "%s: %s\n", sev == SEV_ERROR ? "error" : "warning", text);
}

/// Runs the check into a report; returns the error count.
static unsigned check_into(const dct_tables *t, report_buf *r)
{
    unsigned warnings = 0;
    unsigned errors = dct_tables_run_check(t, report_finding, r, &warnings);
    dct_tables_report_printf(r, "check: %u error(s), %u warning(s)\n", errors, warnings);
    return errors;
}

dct_status dct_tables_check(const dct_tables *t, char *report, size_t report_size)
{
    report_buf r = dct_tables_report_init(report, report_size);
    return check_into(t, &r) == 0 ? DCT_OK : DCT_ERR_VALUE;
}

/* ---- text escaping ----------------------------------------------------- */

/// XML character data (element text or attribute value): the five entities escaped,
/// control characters (not allowed in XML 1.0, and unwanted in one-line fields)
/// and invalid UTF-8 replaced.
void dct_tables_xml_text(FILE *f, const char *s)
{
    const unsigned char *p = (const unsigned char *)s;
    while (p && *p) {
        unsigned char ch = *p;
        switch (ch) {
        case '&':
            fputs("&amp;", f);
            break;
        case '<':
            fputs("&lt;", f);
            break;
        case '>':
            fputs("&gt;", f);
            break;
        case '"':
            fputs("&quot;", f);
            break;
        case '\'':
            fputs("&apos;", f);
            break;
        default:
            if (ch < 0x20 || ch == 0x7F) {
                fputc(' ', f);
            } else {
                size_t n = dct_utf8_sequence(p);
                if (n == 0) {
                    fputc('?', f);
                } else {
                    fwrite(p, 1, n, f);
                    p += n;
                    continue;
                }
            }
            break;
        }
        ++p;
    }
}

/// Printable-ASCII form of free text for DCM lines and XML comments: control
/// characters become spaces, other bytes '?'; in_quotes turns '"' into '\'' (DCM
/// strings have no escape); xml_comment breaks "--" (forbidden in XML comments).
void dct_tables_ascii_text(FILE *f, const char *s, bool in_quotes, bool xml_comment)
{
    char prev = '\0';
    for (const unsigned char *p = (const unsigned char *)dct_tables_str_or(s, ""); *p; ++p) {
        char ch = (char)*p;
        if (*p < 0x20 || *p == 0x7F) {
            ch = ' ';
        } else if (*p >= 0x80) {
            ch = '?';
        } else if (in_quotes && ch == '"') {
            ch = '\'';
        } else if (xml_comment && ch == '-' && prev == '-') {
            ch = '_';
        }
        fputc(ch, f);
        prev = ch;
    }
    if (xml_comment && prev == '-') {
        fputc(' ', f); // a comment may not end in "--->"
    }
}

/// CSV field (RFC 4180): quoted when it holds a comma, quote, CR or LF.
static void csv_field(FILE *f, const char *s)
{
    s = dct_tables_str_or(s, "");
    if (strpbrk(s, ",\"\r\n") == NULL) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (const char *p = s; *p; ++p) {
        if (*p == '"') {
            fputc('"', f);
        }
        fputc(*p, f);
    }
    fputc('"', f);
}

/* ---- atomic file plumbing --------------------------------------------- */

/// Writes one file atomically; reports "wrote PATH" or the error. Runs no check.
static dct_status write_atomic(const dct_tables *t, const char *path, body_fn body, report_buf *r)
{
    dct_atomic_file file;
    errno = 0;
    if (dct_atomic_open(&file, path) != DCT_OK) {
        dct_tables_report_printf(r, "error: %s not written: cannot create a temporary file beside it (%s)\n", path,
                                 errno ? strerror(errno) : "path too long");
        return DCT_ERR_IO;
    }
    if (!body(file.fp, t)) {
        dct_atomic_abort(&file);
        dct_tables_report_printf(r, "error: %s not written: out of memory\n", path);
        return DCT_ERR_NOMEM;
    }
    errno = 0;
    if (dct_atomic_commit(&file) != DCT_OK) {
        int e = errno;
        dct_atomic_abort(&file);
        dct_tables_report_printf(r,
                                 "error: %s not written: %s; the temporary file was removed and any existing %s is "
                                 "unchanged\n",
                                 path, e ? strerror(e) : "write failed", path);
        return DCT_ERR_IO;
    }
    dct_tables_report_printf(r, "wrote %s\n", path);
    return DCT_OK;
}

/// Check, then write one file: the common part of the four public emitters.
static dct_status checked_write(const dct_tables *t, const char *path, body_fn body, char *report, size_t size)
{
    assert(path != NULL);
    report_buf r = dct_tables_report_init(report, size);
    if (check_into(t, &r) != 0) {
        dct_tables_report_printf(&r, "error: %s not written: the hygiene check failed\n", path);
        return DCT_ERR_VALUE;
    }
    return write_atomic(t, path, body, &r);
}

/* ---- CSV --------------------------------------------------------------- */

/// Provenance as "# key: value" lines before the header (docs/tables.md, "CSV layout").
static void csv_provenance(FILE *f, const dct_tables *t)
{
    const dct_tables_provenance *p = &t->provenance;
    char a[NUM_BUF], b[NUM_BUF], c[NUM_BUF], d[NUM_BUF], e[NUM_BUF], g[NUM_BUF];
    dct_labelmap m;
    dct_tables_labels(t, &m);
    const struct {
        const char *key, *value;
    } lines[] = {
        {"dctcal calibration tables", "docs/tables.md"},
        {"created_utc", p->created_utc},
        {"version", p->version},
        {"problem", t->problem},
        {"problem_path", p->problem_path},
        {"problem_sha256", p->problem_sha256},
        {"method", t->method},
        {"fidelity", t->fidelity},
        {"git_revision", dct_tables_str_or(t->git_revision, "unknown")},
        {"note", dct_tables_str_or(t->note, "")},
        {"label_map", m.source},
        {"smoothing", dct_tables_str_or(p->smoothing, "none")},
    };
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; ++i) {
        fprintf(f, "# %s: ", lines[i].key);
        dct_tables_ascii_text(f, lines[i].value, false, false);
        fputc('\n', f);
    }
    fprintf(f, "# seed: %llu\n", (unsigned long long)t->seed);
    fprintf(f,
            "# weights: hub_speed_std %s, stick_slip %s, friction_loss %s, shift_time %s, self_excitation %s, "
            "shuffle %s\n",
            dct_tables_fmt_num(a, p->weight_hub_speed_std), dct_tables_fmt_num(b, p->weight_stick_slip),
            dct_tables_fmt_num(c, p->weight_friction_loss), dct_tables_fmt_num(d, p->weight_shift_time),
            dct_tables_fmt_num(e, p->weight_self_excitation), dct_tables_fmt_num(g, p->weight_shuffle));
    fprintf(f, "# reserve_factor: %s\n# smoothing_weight: %s\n", dct_tables_fmt_num(a, p->reserve_factor),
            dct_tables_fmt_num(b, p->smoothing_weight));
    for (size_t l = 0; l < t->level_count; ++l) {
        const dct_tables_level *lv = &t->levels[l];
        fprintf(f, "# level %zu: input_torque_nm %s, throttle %s, max_friction_loss_J %s, max_shift_time_s %s, ", l,
                dct_tables_fmt_num(a, lv->input_torque_nm), dct_tables_fmt_num(b, lv->throttle),
                dct_tables_fmt_num(c, lv->max_friction_loss_j), dct_tables_fmt_num(d, lv->max_shift_time_s));
        fprintf(f, "ref_hub_speed_std_rpm %s, ref_stick_slip_count %s, ref_friction_loss_J %s, ref_shift_time_s %s\n",
                dct_tables_fmt_num(a, lv->ref_hub_speed_std_rpm), dct_tables_fmt_num(b, lv->ref_stick_slip_count),
                dct_tables_fmt_num(c, lv->ref_friction_loss_j), dct_tables_fmt_num(d, lv->ref_shift_time_s));
    }
}

static void csv_row(FILE *f, const dct_tables *t, const dct_tables_row *row, bool is_stage)
{
    char n[NUM_BUF];
    const dct_tables_level *lv = &t->levels[row->level];
    fprintf(f, "%s,%u", is_stage ? "stage" : "life", row->level);
    fprintf(f, ",%s", dct_tables_fmt_num(n, lv->input_torque_nm));
    fprintf(f, ",%s,", dct_tables_fmt_num(n, lv->throttle));
    csv_field(f, row->stage);
    fprintf(f, ",%s", is_stage ? "" : dct_tables_fmt_num(n, row->life_km));
    const double values[] = {row->rise_rate_bar_per_s,
                             row->max_pressure_bar,
                             row->cost,
                             row->best_cost,
                             row->best_rise_rate_bar_per_s,
                             row->best_max_pressure_bar,
                             row->reserve_pressure_bar,
                             row->capacity_ratio};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; ++i) {
        fprintf(f, ",%s", dct_tables_fmt_num(n, values[i]));
    }
    fprintf(f, ",%d", row->feasible ? 1 : 0);
    fprintf(f, ",%s", dct_tables_fmt_num(n, row->hub_speed_std_rpm));
    fprintf(f, ",%u", row->stick_slip_count);
    const double rest[] = {row->friction_loss_j,
                           row->shift_time_s,
                           row->terms.hub_speed_std,
                           row->terms.stick_slip,
                           row->terms.friction_loss,
                           row->terms.shift_time,
                           row->bounds.rise_rate_min_bar_per_s,
                           row->bounds.rise_rate_max_bar_per_s,
                           row->bounds.max_pressure_min_bar,
                           row->bounds.max_pressure_max_bar};
    for (size_t i = 0; i < sizeof rest / sizeof rest[0]; ++i) {
        fprintf(f, ",%s", dct_tables_fmt_num(n, rest[i]));
    }
    fputc('\n', f);
}

static bool csv_body(FILE *f, const dct_tables *t)
{
    csv_provenance(f, t);
    fputs("kind,level,input_torque_nm,throttle,stage,life_km,rise_rate_bar_per_s,max_pressure_bar,cost,best_cost,"
          "best_rise_rate_bar_per_s,best_max_pressure_bar,reserve_pressure_bar,capacity_ratio,feasible,"
          "hub_speed_std_rpm,stick_slip_count,friction_loss_J,shift_time_s,cost_hub_speed_std,cost_stick_slip,"
          "cost_friction_loss,cost_shift_time,rise_rate_min_bar_per_s,rise_rate_max_bar_per_s,max_pressure_min_bar,"
          "max_pressure_max_bar\n",
          f);
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->stage_count; ++i) {
            csv_row(f, t, stage_row(t, l, i), true);
        }
    }
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            csv_row(f, t, life_row(t, l, i), false);
        }
    }
    return true;
}

dct_status dct_tables_write_csv(const dct_tables *t, const char *path, char *report, size_t report_size)
{
    return checked_write(t, path, csv_body, report, report_size);
}

/* ---- JSON -------------------------------------------------------------- */

/// The same digits as the other three files; null is unreachable after the check.
static json_t *json_num(double v)
{
    return dct_json_real(v, DCT_TABLES_SIGNIFICANT_DIGITS);
}

static json_t *json_row(const dct_tables *t, const dct_tables_row *row, bool is_stage)
{
    json_t *o = json_object();
    const dct_tables_level *lv = &t->levels[row->level];
    int ok = dct_json_set(o, "level", json_integer(row->level));
    ok &= dct_json_set(o, "input_torque_nm", json_num(lv->input_torque_nm));
    ok &= dct_json_set(o, "throttle", json_num(lv->throttle));
    ok &= dct_json_set(o, "stage", dct_json_text(row->stage));
    if (!is_stage) {
        ok &= dct_json_set(o, "life_km", json_num(row->life_km));
    }
    const struct {
        const char *key;
        double value;
    } numbers[] = {
        {"rise_rate_bar_per_s", row->rise_rate_bar_per_s},
        {"max_pressure_bar", row->max_pressure_bar},
        {"cost", row->cost},
        {"best_cost", row->best_cost},
        {"best_rise_rate_bar_per_s", row->best_rise_rate_bar_per_s},
        {"best_max_pressure_bar", row->best_max_pressure_bar},
        {"reserve_pressure_bar", row->reserve_pressure_bar},
        {"capacity_ratio", row->capacity_ratio},
    };
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; ++i) {
        ok &= dct_json_set(o, numbers[i].key, json_num(numbers[i].value));
    }
    ok &= dct_json_set(o, "feasible", json_boolean(row->feasible));
    ok &= dct_json_set(o, "hub_speed_std_rpm", json_num(row->hub_speed_std_rpm));
    ok &= dct_json_set(o, "stick_slip_count", json_integer(row->stick_slip_count));
    ok &= dct_json_set(o, "friction_loss_J", json_num(row->friction_loss_j));
    ok &= dct_json_set(o, "shift_time_s", json_num(row->shift_time_s));
    ok &= dct_json_set(o, "cost_hub_speed_std", json_num(row->terms.hub_speed_std));
    ok &= dct_json_set(o, "cost_stick_slip", json_num(row->terms.stick_slip));
    ok &= dct_json_set(o, "cost_friction_loss", json_num(row->terms.friction_loss));
    ok &= dct_json_set(o, "cost_shift_time", json_num(row->terms.shift_time));
    ok &= dct_json_set(o, "rise_rate_min_bar_per_s", json_num(row->bounds.rise_rate_min_bar_per_s));
    ok &= dct_json_set(o, "rise_rate_max_bar_per_s", json_num(row->bounds.rise_rate_max_bar_per_s));
    ok &= dct_json_set(o, "max_pressure_min_bar", json_num(row->bounds.max_pressure_min_bar));
    ok &= dct_json_set(o, "max_pressure_max_bar", json_num(row->bounds.max_pressure_max_bar));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

/// The rows of one kind, level-major, as a new JSON array (NULL when memory runs out).
static json_t *json_rows(const dct_tables *t, bool is_stage)
{
    json_t *a = json_array();
    const size_t n = is_stage ? t->stage_count : t->life_count;
    for (size_t l = 0; a && l < t->level_count; ++l) {
        for (size_t i = 0; a && i < n; ++i) {
            const dct_tables_row *row = is_stage ? stage_row(t, l, i) : life_row(t, l, i);
            if (json_array_append_new(a, json_row(t, row, is_stage)) != 0) {
                json_decref(a);
                a = NULL;
            }
        }
    }
    return a;
}

static json_t *json_levels(const dct_tables *t)
{
    json_t *a = json_array();
    for (size_t l = 0; a && l < t->level_count; ++l) {
        const dct_tables_level *lv = &t->levels[l];
        json_t *o = json_object();
        int ok = dct_json_set(o, "level", json_integer((json_int_t)l));
        ok &= dct_json_set(o, "input_torque_nm", json_num(lv->input_torque_nm));
        ok &= dct_json_set(o, "throttle", json_num(lv->throttle));
        ok &= dct_json_set(o, "ref_hub_speed_std_rpm", json_num(lv->ref_hub_speed_std_rpm));
        ok &= dct_json_set(o, "ref_stick_slip_count", json_num(lv->ref_stick_slip_count));
        ok &= dct_json_set(o, "ref_friction_loss_J", json_num(lv->ref_friction_loss_j));
        ok &= dct_json_set(o, "ref_shift_time_s", json_num(lv->ref_shift_time_s));
        ok &= dct_json_set(o, "max_friction_loss_J", json_num(lv->max_friction_loss_j));
        ok &= dct_json_set(o, "max_shift_time_s", json_num(lv->max_shift_time_s));
        if (!ok || json_array_append_new(a, o) != 0) {
            json_decref(a);
            a = NULL;
        }
    }
    return a;
}

static json_t *json_provenance(const dct_tables *t)
{
    const dct_tables_provenance *p = &t->provenance;
    dct_labelmap m;
    dct_tables_labels(t, &m);
    json_t *o = json_object(), *w = json_object();
    int ok = dct_json_set(o, "created_utc", dct_json_text(p->created_utc));
    ok &= dct_json_set(o, "version", dct_json_text(p->version));
    ok &= dct_json_set(o, "problem_path", dct_json_text(p->problem_path));
    ok &= dct_json_set(o, "problem_sha256", dct_json_text(p->problem_sha256));
    ok &= dct_json_set(w, "hub_speed_std", json_num(p->weight_hub_speed_std));
    ok &= dct_json_set(w, "stick_slip", json_num(p->weight_stick_slip));
    ok &= dct_json_set(w, "friction_loss", json_num(p->weight_friction_loss));
    ok &= dct_json_set(w, "shift_time", json_num(p->weight_shift_time));
    ok &= dct_json_set(w, "self_excitation", json_num(p->weight_self_excitation));
    ok &= dct_json_set(w, "shuffle", json_num(p->weight_shuffle));
    ok &= dct_json_set(o, "weights", w);
    ok &= dct_json_set(o, "reserve_factor", json_num(p->reserve_factor));
    ok &= dct_json_set(o, "smoothing_weight", json_num(p->smoothing_weight));
    ok &= dct_json_set(o, "smoothing", dct_json_text(dct_tables_str_or(p->smoothing, "none")));
    ok &= dct_json_set(o, "label_map", dct_json_text(m.source));
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

static void json_warning(void *ctx, severity sev, const char *text)
{
    if (sev == SEV_WARNING) { // an error cannot happen: the file is only written after a clean check
        json_array_append_new((json_t *)ctx, dct_json_text(text)); // a lost one fails the size check
    }
}

/// The whole file as a JSON tree; NULL when memory runs out.
static json_t *json_tree(const dct_tables *t)
{
    json_t *root = json_object();
    int ok = dct_json_set(root, "format", dct_json_text("dctcal-calibration-tables"));
    ok &= dct_json_set(root, "format_version", json_integer(2));
    ok &= dct_json_set(root, "problem", dct_json_text(t->problem));
    ok &= dct_json_set(root, "method", dct_json_text(t->method));
    ok &= dct_json_set(root, "fidelity", dct_json_text(t->fidelity));
    // jansson's integers stop at 2^63 - 1; a larger seed is written as a number all the same.
    ok &= dct_json_set(root, "seed",
                       t->seed <= (uint64_t)INT64_MAX ? json_integer((json_int_t)t->seed) : json_real((double)t->seed));
    ok &= dct_json_set(root, "git_revision", dct_json_text(dct_tables_str_or(t->git_revision, "unknown")));
    ok &= dct_json_set(root, "note", dct_json_text(dct_tables_str_or(t->note, "")));
    ok &= dct_json_set(root, "label_prefix", dct_json_text(dct_tables_prefix(t)));
    ok &= dct_json_set(root, "provenance", json_provenance(t));
    ok &= dct_json_set(root, "levels", json_levels(t));
    // The hygiene warnings travel with the data, so a script sees what the check saw.
    json_t *warnings = json_array();
    if (warnings) {
        unsigned count = 0;
        dct_tables_run_check(t, json_warning, warnings, &count);
        ok &= json_array_size(warnings) == count;
    }
    ok &= dct_json_set(root, "warnings", warnings);
    ok &= dct_json_set(root, "stages", json_rows(t, true));
    ok &= dct_json_set(root, "life", json_rows(t, false));
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

static bool json_body(FILE *f, const dct_tables *t)
{
    json_t *root = json_tree(t);
    const size_t flags = JSON_INDENT(2) | JSON_REAL_PRECISION(DCT_TABLES_SIGNIFICANT_DIGITS);
    bool ok = root && json_dumpf(root, f, flags) == 0 && fputc('\n', f) != EOF;
    json_decref(root);
    return ok;
}

dct_status dct_tables_write_json(const dct_tables *t, const char *path, char *report, size_t report_size)
{
    return checked_write(t, path, json_body, report, report_size);
}

dct_status dct_tables_write_dcm(const dct_tables *t, const char *path, char *report, size_t report_size)
{
    return checked_write(t, path, dct_tables_dcm_body, report, report_size);
}

dct_status dct_tables_write_cdfx(const dct_tables *t, const char *path, char *report, size_t report_size)
{
    return checked_write(t, path, dct_tables_cdfx_body, report, report_size);
}

/* ---- all four ---------------------------------------------------------- */

dct_status dct_tables_write_all(const dct_tables *t, const char *dir, char *report, size_t report_size)
{
    assert(dir != NULL);
    static const struct {
        const char *name;
        body_fn body;
    } files[] = {
        {DCT_TABLES_CSV_NAME, csv_body},
        {DCT_TABLES_JSON_NAME, json_body},
        {DCT_TABLES_DCM_NAME, dct_tables_dcm_body},
        {DCT_TABLES_CDFX_NAME, dct_tables_cdfx_body},
    };
    enum {
        FILE_COUNT = sizeof files / sizeof files[0]
    };
    report_buf r = dct_tables_report_init(report, report_size);
    if (check_into(t, &r) != 0) {
        dct_tables_report_printf(&r, "error: nothing written to %s: the hygiene check failed\n", dir);
        return DCT_ERR_VALUE;
    }
    if (dct_mkdirs(dir) != DCT_OK) {
        dct_tables_report_printf(&r, "error: nothing written: cannot create directory %s\n", dir);
        return DCT_ERR_IO;
    }
    for (size_t i = 0; i < FILE_COUNT; ++i) {
        char path[4096];
        if (strlen(dir) + strlen(files[i].name) + 2 > sizeof path) {
            dct_tables_report_printf(&r, "error: %s/%s not written: path too long\n", dir, files[i].name);
            return DCT_ERR_IO;
        }
        dct_path_join(path, sizeof path, dir, files[i].name);
        if (write_atomic(t, path, files[i].body, &r) != DCT_OK) {
            for (size_t j = i + 1; j < FILE_COUNT; ++j) {
                dct_tables_report_printf(&r, "not attempted: %s\n", files[j].name);
            }
            if (i > 0) {
                dct_tables_report_printf(&r, "the %zu file(s) written before it are complete\n", i);
            }
            return DCT_ERR_IO;
        }
    }
    return DCT_OK;
}
