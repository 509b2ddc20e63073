// SPDX-License-Identifier: MIT
/// The calibration report (dctcal/tables_report.h): one self-contained HTML5 file that a
/// reader opens in any browser, without dctcal and without a network: inline CSS, the
/// pictures as base64 data URIs, no script, no external reference.
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/utf8.h"
#include "dctcal/fsutil.h"
#include "dctcal/tables_report.h"
#include "tables/tables_flags.h"

/// PNG files larger than this are refused (a picture of dctcal is well under 1 MiB).
#define REPORT_MAX_PNG_BYTES (64L * 1024 * 1024)

static const unsigned char png_signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

static const char report_css[] =
    "body{font-family:sans-serif;margin:1.5em auto;max-width:1300px;padding:0 1em;color:#222;line-height:1.4}\n"
    "h1{font-size:1.6em}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #ccc}\n"
    "table{border-collapse:collapse;margin:0.6em 0 1.2em 0;font-size:0.92em}\n"
    "th,td{border:1px solid #bbb;padding:0.2em 0.5em}th{background:#f0f0f0;text-align:left}\n"
    "td.n{text-align:right;font-variant-numeric:tabular-nums}\n"
    "td.warn{background:#ffd9a8;outline:2px solid #d62728;outline-offset:-2px}\n"
    "td.warn::after{content:\" \\26A0\";color:#d62728}\n"
    "caption{text-align:left;font-weight:bold;padding:0.3em 0}\n"
    ".note{color:#555;font-size:0.9em}code{background:#f4f4f4;padding:0 0.2em}\n"
    "figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ccc}\n"
    "figcaption{color:#333;font-size:0.92em;margin-top:0.3em}\n"
    "ul.warnings li{font-family:monospace;font-size:0.88em;margin:0.2em 0}\n"
    "ul.findings{font-size:0.88em;color:#444;margin-top:-0.6em}\n";

/// Text with & < > " ' escaped, control characters as spaces and bytes that are not
/// UTF-8 as U+FFFD: the file declares UTF-8 and stays valid whatever the input holds.
static void html_text(FILE *f, const char *s)
{
    if (!s) return;
    const unsigned char *u = (const unsigned char *)s;
    while (*u) {
        size_t n = dct_utf8_sequence(u);
        if (n == 0) {
            fputs("\xEF\xBF\xBD", f);
            ++u;
            continue;
        }
        switch (*u) {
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
            fputs("&#39;", f);
            break;
        default:
            if (*u < 0x20 || *u == 0x7f) {
                fputc(' ', f);
            } else {
                fwrite(u, 1, n, f);
            }
        }
        u += n;
    }
}

/// 4 significant digits in fixed notation (docs/report.md): what a reader compares; "—" for a
/// number that does not exist (a cost ratio over a best cost of 0), never inf or nan.
static const char *num4(char buf[48], double v)
{
    if (!isfinite(v)) {
        snprintf(buf, 48, "\u2014");
    } else if (v == 0.0) {
        snprintf(buf, 48, "0");
    } else if (fabs(v) < 1e-4 || fabs(v) >= 1e15) {
        snprintf(buf, 48, "%.4g", v);
    } else {
        int e = (int)floor(log10(fabs(v)));
        snprintf(buf, 48, "%.*f", e >= 3 ? 0 : 3 - e, v);
    }
    return buf;
}

/// A number cell; with a finding, highlighted and explained in its title.
static void num_cell(FILE *f, double v, const char *why)
{
    char b[48];
    if (why && why[0]) {
        fputs("<td class=\"n warn\" title=\"", f);
        html_text(f, why);
        fprintf(f, "\">%s</td>", num4(b, v));
    } else {
        fprintf(f, "<td class=\"n\">%s</td>", num4(b, v));
    }
}

static void text_row(FILE *f, const char *key, const char *value)
{
    fputs("<tr><th>", f);
    html_text(f, key);
    fputs("</th><td>", f);
    html_text(f, value);
    fputs("</td></tr>\n", f);
}

static void num_row(FILE *f, const char *key, double value, const char *unit)
{
    char b[64];
    snprintf(b, sizeof b, "%.10g%s%s", value, unit[0] ? " " : "", unit);
    text_row(f, key, b);
}

static void provenance_section(FILE *f, const dct_tables *t)
{
    const dct_tables_provenance *pv = &t->provenance;
    char b[64];
    fputs("<h2 id=\"provenance\">Provenance</h2>\n<table>\n", f);
    text_row(f, "created (UTC)", pv->created_utc);
    text_row(f, "dctcal version", pv->version);
    text_row(f, "source revision", t->git_revision ? t->git_revision : "unknown");
    text_row(f, "problem file", pv->problem_path);
    text_row(f, "problem file SHA-256", pv->problem_sha256);
    text_row(f, "problem", t->problem);
    text_row(f, "search method", t->method);
    text_row(f, "fidelity", t->fidelity);
    snprintf(b, sizeof b, "%" PRIu64, t->seed);
    text_row(f, "seed", b);
    if (t->note && t->note[0]) text_row(f, "note", t->note);
    num_row(f, "weight: hub speed std", pv->weight_hub_speed_std, "");
    num_row(f, "weight: stick-slip", pv->weight_stick_slip, "");
    num_row(f, "weight: friction loss", pv->weight_friction_loss, "");
    num_row(f, "weight: shift time", pv->weight_shift_time, "");
    num_row(f, "weight: self-excitation", pv->weight_self_excitation, "");
    num_row(f, "weight: shuffle", pv->weight_shuffle, "");
    num_row(f, "torque-capacity reserve factor", pv->reserve_factor, "x input torque");
    num_row(f, "smoothing weight", pv->smoothing_weight, "");
    text_row(f, "smoothing", pv->smoothing ? pv->smoothing : "");
    fputs("</table>\n<table id=\"levels\">\n<caption>Input-torque levels: cost references and limits</caption>\n"
          "<tr><th>input torque (N m)</th><th>throttle</th><th>ref. hub speed std (rpm)</th>"
          "<th>ref. stick-slip (count)</th><th>ref. friction loss (J)</th><th>ref. shift time (s)</th>"
          "<th>max friction loss (J)</th><th>max shift time (s)</th></tr>\n",
          f);
    for (size_t l = 0; l < t->level_count; ++l) {
        const dct_tables_level *lv = &t->levels[l];
        fputs("<tr>", f);
        const double v[8] = {
            lv->input_torque_nm,     lv->throttle,         lv->ref_hub_speed_std_rpm, lv->ref_stick_slip_count,
            lv->ref_friction_loss_j, lv->ref_shift_time_s, lv->max_friction_loss_j,   lv->max_shift_time_s};
        for (int k = 0; k < 8; ++k) fprintf(f, "<td class=\"n\">%.10g</td>", v[k]);
        fputs("</tr>\n", f);
    }
    fputs("</table>\n", f);
}

/// The life-axis header of a map: life in km, and the stage label of each point if any.
static void life_header(FILE *f, const dct_tables *t, const char *corner)
{
    fprintf(f, "<tr><th>%s</th>", corner);
    for (size_t i = 0; i < t->life_count; ++i) fprintf(f, "<th>%.0f</th>", t->life_rows[i].life_km);
    fputs("</tr>\n", f);
    bool labelled = false;
    for (size_t i = 0; i < t->life_count; ++i)
        labelled = labelled || (t->life_rows[i].stage && t->life_rows[i].stage[0]);
    if (!labelled) return;
    fputs("<tr><th>stage</th>", f);
    for (size_t i = 0; i < t->life_count; ++i) {
        fputs("<th>", f);
        html_text(f, t->life_rows[i].stage ? t->life_rows[i].stage : "");
        fputs("</th>", f);
    }
    fputs("</tr>\n", f);
}

/// The highlighted cells of a map as a list, for a reader who cannot hover (print, PDF).
static void map_findings(FILE *f, const dct_tables *t, bool rise_rate)
{
    char why[1024];
    size_t count = 0;
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            const dct_tables_row *r = &t->life_rows[l * t->life_count + i];
            unsigned flags = dct_tables_life_flags(t, l, i) & (rise_rate ? DCT_TF_RR_MASK : DCT_TF_PM_MASK);
            if (!flags) continue;
            dct_tables_flags_text(t, r, i > 0 ? r - 1 : NULL, flags, why, sizeof why);
            fprintf(f, "%s<li>%g N m, %.0f km: ", count++ ? "" : "<ul class=\"findings\">\n",
                    t->levels[l].input_torque_nm, r->life_km);
            html_text(f, why);
            fputs("</li>\n", f);
        }
    }
    if (count) fputs("</ul>\n", f);
}

/// One map (torque rows x life columns) of the rise rate or the maximum pressure.
static void map_table(FILE *f, const dct_tables *t, bool rise_rate)
{
    fprintf(f, "<table id=\"%s\">\n<caption>%s</caption>\n", rise_rate ? "map-rise-rate" : "map-max-pressure",
            rise_rate ? "On-coming pressure rise rate (bar/s)" : "On-coming maximum pressure (bar)");
    life_header(f, t, "input torque (N m) \\ life (km)");
    char why[1024];
    for (size_t l = 0; l < t->level_count; ++l) {
        fprintf(f, "<tr><th>%g</th>", t->levels[l].input_torque_nm);
        for (size_t i = 0; i < t->life_count; ++i) {
            const dct_tables_row *r = &t->life_rows[l * t->life_count + i];
            unsigned flags = dct_tables_life_flags(t, l, i) & (rise_rate ? DCT_TF_RR_MASK : DCT_TF_PM_MASK);
            dct_tables_flags_text(t, r, i > 0 ? r - 1 : NULL, flags, why, sizeof why);
            num_cell(f, rise_rate ? r->rise_rate_bar_per_s : r->max_pressure_bar, why);
        }
        fputs("</tr>\n", f);
    }
    fputs("</table>\n", f);
    map_findings(f, t, rise_rate);
}

static void maps_section(FILE *f, const dct_tables *t)
{
    fputs("<h2 id=\"maps\">Maps over input torque and clutch life</h2>\n"
          "<p class=\"note\">The values a transmission controller would be given: one row per input torque (the "
          "engine torque at the shift command), one column per point of clutch life. A highlighted cell has a "
          "finding; hover over it (or read the list under <a href=\"#warnings\">Warnings</a>) for the reason: a "
          "value on a search bound, a cost more than ",
          f);
    fprintf(f,
            "%.2f&#215; the best cost found for that entry, an infeasible entry, a jump of more than %.0f&#160;%% of "
            "the variable's range from the previous life point, or a curve that changes direction more than %d "
            "time%s.</p>\n",
            DCT_TABLES_ENTRY_COST_RATIO, 100.0 * DCT_TABLES_JUMP_FRACTION, DCT_TABLES_MAX_REVERSALS,
            DCT_TABLES_MAX_REVERSALS == 1 ? "" : "s");
    map_table(f, t, true);
    map_table(f, t, false);
}

static void stages_section(FILE *f, const dct_tables *t)
{
    fputs("<h2 id=\"stages\">Life stages</h2>\n<table id=\"stages-table\">\n"
          "<tr><th>stage</th><th>input torque (N m)</th><th>rise rate (bar/s)</th><th>maximum pressure (bar)</th>"
          "<th>cost</th><th>best cost</th><th>cost / best</th><th>feasible</th><th>hub speed std (rpm)</th>"
          "<th>stick-slip (count)</th><th>friction loss (J)</th><th>shift time (s)</th>"
          "<th>reserve pressure (bar)</th><th>capacity / input torque</th></tr>\n",
          f);
    char why[1024];
    for (size_t s = 0; s < t->stage_count; ++s) {
        for (size_t l = 0; l < t->level_count; ++l) {
            const dct_tables_row *r = &t->stage_rows[l * t->stage_count + s];
            unsigned flags = dct_tables_entry_flags(t, r);
            fputs("<tr><th>", f);
            html_text(f, r->stage);
            fprintf(f, "</th><td class=\"n\">%g</td>", t->levels[l].input_torque_nm);
            dct_tables_flags_text(t, r, NULL, flags & DCT_TF_RR_MASK, why, sizeof why);
            num_cell(f, r->rise_rate_bar_per_s, why);
            dct_tables_flags_text(t, r, NULL, flags & DCT_TF_PM_MASK, why, sizeof why);
            num_cell(f, r->max_pressure_bar, why);
            num_cell(f, r->cost, NULL);
            num_cell(f, r->best_cost, NULL);
            dct_tables_flags_text(t, r, NULL, flags & DCT_TF_COST, why, sizeof why);
            num_cell(f, dct_tables_cost_ratio(r), why);
            fprintf(f, "<td%s>%s</td>", r->feasible ? "" : " class=\"warn\" title=\"a limit is exceeded\"",
                    r->feasible ? "yes" : "no");
            num_cell(f, r->hub_speed_std_rpm, NULL);
            fprintf(f, "<td class=\"n\">%u</td>", r->stick_slip_count);
            num_cell(f, r->friction_loss_j, NULL);
            num_cell(f, r->shift_time_s, NULL);
            num_cell(f, r->reserve_pressure_bar, NULL);
            dct_tables_flags_text(t, r, NULL, flags & DCT_TF_RESERVE, why, sizeof why);
            num_cell(f, r->capacity_ratio, why);
            fputs("</tr>\n", f);
        }
    }
    fputs("</table>\n", f);
}

/// cost / best over the life rows of level l.
static double level_sum_ratio(const dct_tables *t, size_t l)
{
    double cost = 0.0, best = 0.0;
    for (size_t i = 0; i < t->life_count; ++i) {
        cost += t->life_rows[l * t->life_count + i].cost;
        best += t->life_rows[l * t->life_count + i].best_cost;
    }
    return best > 0.0 ? cost / best : NAN;
}

static void cost_ratio_table(FILE *f, const dct_tables *t)
{
    fputs("<table id=\"cost-ratio\">\n<caption>Table cost / best cost found, per entry</caption>\n", f);
    life_header(f, t, "input torque (N m) \\ life (km)");
    char why[1024];
    for (size_t l = 0; l < t->level_count; ++l) {
        fprintf(f, "<tr><th>%g</th>", t->levels[l].input_torque_nm);
        for (size_t i = 0; i < t->life_count; ++i) {
            const dct_tables_row *r = &t->life_rows[l * t->life_count + i];
            dct_tables_flags_text(t, r, NULL, dct_tables_entry_flags(t, r) & DCT_TF_COST, why, sizeof why);
            num_cell(f, dct_tables_cost_ratio(r), why);
        }
        fputs("</tr>\n", f);
    }
    fputs("</table>\n<table id=\"cost-sum\">\n<caption>Summed over each level's life points</caption>\n"
          "<tr><th>input torque (N m)</th><th>sum of table costs / sum of best costs</th></tr>\n",
          f);
    for (size_t l = 0; l < t->level_count; ++l) {
        double ratio = level_sum_ratio(t, l);
        char over[160] = "";
        if (ratio > DCT_TABLES_SUM_COST_RATIO) {
            snprintf(over, sizeof over, "above the limit %.2f x", DCT_TABLES_SUM_COST_RATIO);
        }
        fprintf(f, "<tr><th>%g</th>", t->levels[l].input_torque_nm);
        num_cell(f, ratio, over);
        fputs("</tr>\n", f);
    }
    fputs("</table>\n", f);
}

static void entry_details(FILE *f, const dct_tables *t)
{
    fputs("<details><summary>Every life entry: cost, best cost and where it was found</summary>\n"
          "<table id=\"entries\">\n<tr><th>input torque (N m)</th><th>life (km)</th><th>cost</th><th>best cost</th>"
          "<th>cost / best</th><th>best rise rate (bar/s)</th><th>best maximum pressure (bar)</th>"
          "<th>feasible</th><th>hub speed std (rpm)</th><th>stick-slip (count)</th><th>friction loss (J)</th>"
          "<th>shift time (s)</th><th>capacity / input torque</th></tr>\n",
          f);
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            const dct_tables_row *r = &t->life_rows[l * t->life_count + i];
            fprintf(f, "<tr><td class=\"n\">%g</td><td class=\"n\">%.0f</td>", t->levels[l].input_torque_nm,
                    r->life_km);
            num_cell(f, r->cost, NULL);
            num_cell(f, r->best_cost, NULL);
            num_cell(f, dct_tables_cost_ratio(r), NULL);
            num_cell(f, r->best_rise_rate_bar_per_s, NULL);
            num_cell(f, r->best_max_pressure_bar, NULL);
            fprintf(f, "<td>%s</td>", r->feasible ? "yes" : "no");
            num_cell(f, r->hub_speed_std_rpm, NULL);
            fprintf(f, "<td class=\"n\">%u</td>", r->stick_slip_count);
            num_cell(f, r->friction_loss_j, NULL);
            num_cell(f, r->shift_time_s, NULL);
            num_cell(f, r->capacity_ratio, NULL);
            fputs("</tr>\n", f);
        }
    }
    fputs("</table>\n</details>\n", f);
}

static void cost_section(FILE *f, const dct_tables *t)
{
    fprintf(f,
            "<h2 id=\"cost\">Cost of the table against the best cost found</h2>\n"
            "<p class=\"note\">The table is smoothed along life, so an entry may cost more than the best "
            "calibration any search found for it. Limits: at most %.2f&#215; per entry and %.2f&#215; summed over "
            "a level's life points.</p>\n",
            DCT_TABLES_ENTRY_COST_RATIO, DCT_TABLES_SUM_COST_RATIO);
    cost_ratio_table(f, t);
    entry_details(f, t);
}

static void warnings_section(FILE *f, const char *warnings)
{
    fputs("<h2 id=\"warnings\">Warnings</h2>\n", f);
    size_t count = 0;
    for (const char *s = warnings; s && *s;) {
        size_t n = strcspn(s, "\n");
        bool blank = true;
        for (size_t k = 0; k < n; ++k) blank = blank && (s[k] == ' ' || s[k] == '\t' || s[k] == '\r');
        if (!blank) {
            fputs(count++ ? "<li>" : "<ul class=\"warnings\" id=\"warnings-list\">\n<li>", f);
            char *line = strndup(s, n);
            html_text(f, line ? line : "(out of memory)");
            free(line);
            fputs("</li>\n", f);
        }
        s += n + (s[n] == '\n');
    }
    fputs(count ? "</ul>\n" : "<p>No warnings.</p>\n", f);
}

typedef struct png_blob {
    unsigned char *bytes;
    size_t size;
} png_blob;

static void base64(FILE *f, const unsigned char *b, size_t n)
{
    static const char abc[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    char out[4];
    for (size_t i = 0; i < n; i += 3) {
        unsigned v = (unsigned)b[i] << 16 | (i + 1 < n ? (unsigned)b[i + 1] << 8 : 0) | (i + 2 < n ? b[i + 2] : 0);
        out[0] = abc[v >> 18 & 63];
        out[1] = abc[v >> 12 & 63];
        out[2] = i + 1 < n ? abc[v >> 6 & 63] : '=';
        out[3] = i + 2 < n ? abc[v & 63] : '=';
        fwrite(out, 1, 4, f);
    }
}

static void figures_section(FILE *f, const png_blob *pngs, const char *const *paths, const char *const *captions,
                            size_t count)
{
    fputs("<h2 id=\"pictures\">Pictures</h2>\n", f);
    if (count == 0) fputs("<p>No pictures.</p>\n", f);
    for (size_t k = 0; k < count; ++k) {
        const char *caption = captions && captions[k] ? captions[k] : paths[k];
        const char *slash = strrchr(caption, '/');
        if (!(captions && captions[k]) && slash) caption = slash + 1;
        fputs("<figure>\n<img alt=\"", f);
        html_text(f, caption);
        fputs("\" src=\"data:image/png;base64,", f);
        base64(f, pngs[k].bytes, pngs[k].size);
        fputs("\">\n<figcaption>", f);
        html_text(f, caption);
        fputs("</figcaption>\n</figure>\n", f);
    }
}

/// Reads every picture before anything is written: a missing or broken one leaves the
/// report as it was.
static dct_status read_png(const char *path, png_blob *out, char *msg, size_t msg_size)
{
    out->bytes = NULL;
    out->size = 0;
    FILE *f = path ? fopen(path, "rb") : NULL;
    long size = -1;
    if (f && fseek(f, 0, SEEK_END) == 0) size = ftell(f);
    if (!f || size < 0 || fseek(f, 0, SEEK_SET) != 0) {
        if (f) fclose(f);
        dct_tables_msg(msg, msg_size, "cannot read the picture '%s'", path ? path : "(null)");
        return DCT_ERR_IO;
    }
    if (size < (long)sizeof png_signature || size > REPORT_MAX_PNG_BYTES) {
        fclose(f);
        dct_tables_msg(msg, msg_size, "picture '%s': %ld bytes, expected a PNG file of at most %ld bytes", path, size,
                       REPORT_MAX_PNG_BYTES);
        return DCT_ERR_VALUE;
    }
    out->bytes = malloc((size_t)size);
    if (!out->bytes) {
        fclose(f);
        dct_tables_msg(msg, msg_size, "out of memory reading '%s'", path);
        return DCT_ERR_NOMEM;
    }
    out->size = fread(out->bytes, 1, (size_t)size, f);
    bool bad = ferror(f) || out->size != (size_t)size;
    fclose(f);
    if (bad) {
        dct_tables_msg(msg, msg_size, "cannot read the picture '%s'", path);
        return DCT_ERR_IO;
    }
    if (memcmp(out->bytes, png_signature, sizeof png_signature) != 0) {
        dct_tables_msg(msg, msg_size, "picture '%s' is not a PNG file (no PNG signature)", path);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

static void report_body(FILE *f, const dct_tables *t, const png_blob *pngs, const char *const *png_paths,
                        const char *const *png_captions, size_t png_count, const char *warnings)
{
    fputs("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Calibration report: ", f);
    html_text(f, t->problem);
    fprintf(f, "</title>\n<style>\n%s</style>\n</head>\n<body>\n<h1>Calibration report: ", report_css);
    html_text(f, t->problem);
    fputs("</h1>\n<p>The on-coming clutch calibration (pressure rise rate and maximum pressure) found by dctcal ", f);
    fprintf(f, "for %zu input-torque level%s &#215; %zu points of clutch life and %zu life stage%s, ", t->level_count,
            t->level_count == 1 ? "" : "s", t->life_count, t->stage_count, t->stage_count == 1 ? "" : "s");
    fputs("with how it was made and what to check before flashing it. The same values are in calibration.csv, "
          "calibration.json, calibration.dcm and calibration.cdfx beside this file.</p>\n"
          "<p>Contents: <a href=\"#provenance\">provenance</a> &#183; <a href=\"#maps\">maps</a> &#183; "
          "<a href=\"#stages\">life stages</a> &#183; <a href=\"#cost\">cost against the best found</a> &#183; "
          "<a href=\"#warnings\">warnings</a> &#183; <a href=\"#pictures\">pictures</a></p>\n",
          f);
    provenance_section(f, t);
    maps_section(f, t);
    stages_section(f, t);
    cost_section(f, t);
    warnings_section(f, warnings);
    figures_section(f, pngs, png_paths, png_captions, png_count);
    fputs("<p class=\"note\">Written by ", f);
    html_text(f, t->provenance.version);
    fputs(" on ", f);
    html_text(f, t->provenance.created_utc);
    fputs(".</p>\n</body>\n</html>\n", f);
}

dct_status dct_tables_write_report(const dct_tables *t, const char *html_path, const char *const *png_paths,
                                   const char *const *png_captions, size_t png_count, const char *warnings, char *msg,
                                   size_t msg_size)
{
    dct_status st = dct_tables_view_ok(t, html_path ? html_path : "report", msg, msg_size);
    if (st != DCT_OK) return st;
    if (png_count > 0 && !png_paths) {
        dct_tables_msg(msg, msg_size, "%s: %zu pictures but no paths", html_path, png_count);
        return DCT_ERR_VALUE;
    }
    png_blob *pngs = calloc(png_count ? png_count : 1, sizeof *pngs);
    if (!pngs) {
        dct_tables_msg(msg, msg_size, "out of memory writing '%s'", html_path);
        return DCT_ERR_NOMEM;
    }
    for (size_t k = 0; k < png_count && st == DCT_OK; ++k) st = read_png(png_paths[k], &pngs[k], msg, msg_size);
    dct_atomic_file out;
    if (st == DCT_OK && dct_atomic_open(&out, html_path) != DCT_OK) {
        dct_tables_msg(msg, msg_size, "cannot create '%s' (or its temporary file beside it)",
                       html_path ? html_path : "(null)");
        st = DCT_ERR_IO;
    } else if (st == DCT_OK) {
        report_body(out.fp, t, pngs, png_paths, png_captions, png_count, warnings);
        if (dct_atomic_commit(&out) != DCT_OK) {
            // errno of the failed write, flush or rename (ENOSPC on a full disk)
            dct_tables_msg(msg, msg_size, "cannot write '%s' (%s): nothing of it is kept", html_path, strerror(errno));
            st = DCT_ERR_IO;
        } else {
            dct_tables_msg(msg, msg_size, "wrote %s", html_path);
        }
    }
    for (size_t k = 0; k < png_count; ++k) free(pngs[k].bytes);
    free(pngs);
    return st;
}
