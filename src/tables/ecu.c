// SPDX-License-Identifier: MIT
// The two formats a calibration tool imports (docs/tables.md): DCM (KONSERVIERUNG_FORMAT
// 2.0) and CDFX (ASAM CDF 2.0). Both follow the label map: names, units, shared or
// standard axes, and values rounded to the map's resolution.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "tables/tables_impl.h"

/// What one written object is: a map over torque x life, or a stage curve over torque.
typedef struct ecu_object {
    dct_labelmap_output_id id;
    variable var;
    size_t stage; ///< stage curves: the stage index
    bool is_map;
    char name[LABEL_BUF];
} ecu_object;

enum {
    MAX_OBJECTS = 2 + 2 * DCT_TABLES_MAX_STAGES, ///< check.c caps the stages
    DCM_VALUES_PER_LINE = 6
};

/// The objects in file order: the two maps, then per stage its two curves.
static size_t ecu_objects(const dct_tables *t, const dct_labelmap *m, ecu_object *out)
{
    size_t n = 0;
    for (variable v = VAR_RISE_RATE; v < VAR_COUNT; ++v) {
        out[n] = (ecu_object){dct_tables_variables[v].map_output, v, 0, true, ""};
        dct_labelmap_output_name(m, out[n].id, NULL, out[n].name, sizeof out[n].name);
        ++n;
    }
    for (size_t s = 0; s < t->stage_count && n + 2 <= MAX_OBJECTS; ++s) {
        for (variable v = VAR_RISE_RATE; v < VAR_COUNT; ++v) {
            out[n] = (ecu_object){dct_tables_variables[v].stage_output, v, s, false, ""};
            dct_labelmap_output_name(m, out[n].id, stage_row(t, 0, s)->stage, out[n].name, sizeof out[n].name);
            ++n;
        }
    }
    return n;
}

/// The value written at torque level l (and life point i for a map), at the map's resolution.
static double ecu_value(const dct_tables *t, const dct_labelmap *m, const ecu_object *o, size_t l, size_t i)
{
    const dct_tables_row *row = o->is_map ? life_row(t, l, i) : stage_row(t, l, o->stage);
    return dct_tables_written_value(&m->outputs[o->id], row, o->var);
}

static double axis_value(const dct_tables *t, dct_labelmap_axis_id a, size_t i)
{
    return a == DCT_LABELMAP_AXIS_TORQUE ? t->levels[i].input_torque_nm : life_row(t, 0, i)->life_km;
}

static size_t axis_count(const dct_tables *t, dct_labelmap_axis_id a)
{
    return a == DCT_LABELMAP_AXIS_TORQUE ? t->level_count : t->life_count;
}

static const char *const axis_what[DCT_LABELMAP_AXIS_COUNT] = {"Input torque at the shift command (engine torque)",
                                                               "Clutch life"};

/* ---- the comment header of DCM and CDFX -------------------------------- */

typedef struct comment_sink {
    FILE *f;
    const char *lead;
    bool xml_comment;
} comment_sink;

static void comment_text(const comment_sink *w, const char *key, const char *value)
{
    fprintf(w->f, "%s%-15s ", w->lead, key);
    dct_tables_ascii_text(w->f, value, false, w->xml_comment);
    fputc('\n', w->f);
}

static void comment_warning(void *ctx, severity sev, const char *text)
{
    (void)sev;
    const comment_sink *w = ctx;
    fprintf(w->f, "%swarning: ", w->lead);
    dct_tables_ascii_text(w->f, text, false, w->xml_comment);
    fputc('\n', w->f);
}

/// Per output: the search bounds (envelope over the rows it is made of), the physical
/// limits and the resolution of the label map.
static void comment_limits(const comment_sink *w, const dct_tables *t, const dct_labelmap *m)
{
    char a[NUM_BUF], b[NUM_BUF], r[NUM_BUF];
    ecu_object objects[MAX_OBJECTS];
    size_t n = ecu_objects(t, m, objects);
    for (size_t k = 0; k < n; ++k) {
        const ecu_object *o = &objects[k];
        double lo = INFINITY, hi = -INFINITY;
        for (size_t l = 0; l < t->level_count; ++l) {
            for (size_t i = 0; i < (o->is_map ? t->life_count : 1); ++i) {
                double x, y;
                dct_tables_bounds_of(o->is_map ? life_row(t, l, i) : stage_row(t, l, o->stage), o->var, &x, &y);
                lo = fmin(lo, x);
                hi = fmax(hi, y);
            }
        }
        const dct_labelmap_output *out = &m->outputs[o->id];
        fprintf(w->f, "%slimits          %s: search bounds %s .. %s %s", w->lead, o->name, dct_tables_fmt_num(a, lo),
                dct_tables_fmt_num(b, hi), out->unit);
        if (out->has_limits) {
            fprintf(w->f, "; physical limits %s .. %s %s", dct_tables_fmt_num(a, out->min),
                    dct_tables_fmt_num(b, out->max), out->unit);
        }
        if (out->resolution > 0.0) {
            fprintf(w->f, "; resolution %s %s", dct_tables_fmt_num(r, out->resolution), out->unit);
        } else {
            fputs("; full precision", w->f);
        }
        fputc('\n', w->f);
    }
}

/// Provenance, levels with their limits and references, axes, limits and hygiene warnings,
/// one comment line each.
static void comment_lines(FILE *f, const dct_tables *t, const char *lead, bool xml_comment)
{
    const comment_sink w = {f, lead, xml_comment};
    const dct_tables_provenance *p = &t->provenance;
    char a[NUM_BUF], b[NUM_BUF], c[NUM_BUF], d[NUM_BUF], e[NUM_BUF], g[NUM_BUF], line[512];
    dct_labelmap m;
    dct_tables_labels(t, &m);
    fprintf(f, "%sdctcal calibration tables: on-coming clutch calibration over input torque x clutch life\n", lead);
    fprintf(f, "%sformat and names: docs/tables.md\n", lead);
    comment_text(&w, "created", p->created_utc);
    comment_text(&w, "version", p->version);
    comment_text(&w, "problem", t->problem);
    comment_text(&w, "problem file", p->problem_path);
    comment_text(&w, "problem sha256", p->problem_sha256);
    comment_text(&w, "method", t->method);
    comment_text(&w, "fidelity", t->fidelity);
    fprintf(f, "%s%-15s %llu\n", lead, "seed", (unsigned long long)t->seed);
    comment_text(&w, "git revision", dct_tables_str_or(t->git_revision, "unknown"));
    comment_text(&w, "note", dct_tables_str_or(t->note, ""));
    comment_text(&w, "label map", m.source);
    snprintf(line, sizeof line,
             "hub_speed_std %s, stick_slip %s, friction_loss %s, shift_time %s, self_excitation %s, "
             "shuffle %s",
             dct_tables_fmt_num(a, p->weight_hub_speed_std), dct_tables_fmt_num(b, p->weight_stick_slip),
             dct_tables_fmt_num(c, p->weight_friction_loss), dct_tables_fmt_num(d, p->weight_shift_time),
             dct_tables_fmt_num(e, p->weight_self_excitation), dct_tables_fmt_num(g, p->weight_shuffle));
    comment_text(&w, "cost weights", line);
    comment_text(&w, "reserve factor", dct_tables_fmt_num(a, p->reserve_factor));
    snprintf(line, sizeof line, "weight %s: %s", dct_tables_fmt_num(a, p->smoothing_weight),
             dct_tables_str_or(p->smoothing, "none"));
    comment_text(&w, "smoothing", line);
    for (size_t l = 0; l < t->level_count; ++l) {
        const dct_tables_level *lv = &t->levels[l];
        char key[32];
        snprintf(key, sizeof key, "level %zu", l);
        int k = snprintf(line, sizeof line,
                         "input torque %s N m, throttle %s; limits friction loss <= %s J, shift "
                         "time <= %s s; ",
                         dct_tables_fmt_num(a, lv->input_torque_nm), dct_tables_fmt_num(b, lv->throttle),
                         dct_tables_fmt_num(c, lv->max_friction_loss_j), dct_tables_fmt_num(d, lv->max_shift_time_s));
        size_t used = k > 0 && (size_t)k < sizeof line ? (size_t)k : 0;
        snprintf(line + used, sizeof line - used,
                 "references hub speed std %s rpm, stick-slip %s, friction loss %s J, shift time %s s",
                 dct_tables_fmt_num(a, lv->ref_hub_speed_std_rpm), dct_tables_fmt_num(b, lv->ref_stick_slip_count),
                 dct_tables_fmt_num(c, lv->ref_friction_loss_j), dct_tables_fmt_num(d, lv->ref_shift_time_s));
        comment_text(&w, key, line);
    }
    for (int ax = 0; ax < DCT_LABELMAP_AXIS_COUNT; ++ax) {
        const dct_labelmap_axis *x = &m.axes[ax];
        size_t n = axis_count(t, (dct_labelmap_axis_id)ax);
        snprintf(line, sizeof line, "%zu points, %s .. %s %s, %s%s", n,
                 dct_tables_fmt_num(a, axis_value(t, (dct_labelmap_axis_id)ax, 0)),
                 dct_tables_fmt_num(b, axis_value(t, (dct_labelmap_axis_id)ax, n - 1)), x->unit,
                 x->kind == DCT_LABELMAP_AXIS_SHARED ? "shared axis " : "standard axis",
                 x->kind == DCT_LABELMAP_AXIS_SHARED ? x->name : "");
        comment_text(&w, ax == DCT_LABELMAP_AXIS_TORQUE ? "torque axis" : "life axis", line);
    }
    comment_limits(&w, t, &m);
    unsigned warnings = 0;
    dct_tables_run_check(t, comment_warning, (void *)&w, &warnings);
    if (warnings == 0) {
        fprintf(f, "%swarning: none\n", lead);
    }
}

/* ---- DCM (KONSERVIERUNG_FORMAT 2.0) ------------------------------------ */

/// `keyword` lines (ST/X or WERT) with at most DCM_VALUES_PER_LINE values each.
static void dcm_values(FILE *f, const char *keyword, const double *v, size_t n)
{
    char s[NUM_BUF];
    for (size_t i = 0; i < n; ++i) {
        if (i % DCM_VALUES_PER_LINE == 0) {
            fprintf(f, "   %-4s", keyword);
        }
        fprintf(f, "   %s", dct_tables_fmt_num(s, v[i]));
        if (i % DCM_VALUES_PER_LINE == DCM_VALUES_PER_LINE - 1 || i + 1 == n) {
            fputc('\n', f);
        }
    }
}

static void dcm_axis_values(FILE *f, const char *keyword, const dct_tables *t, dct_labelmap_axis_id a)
{
    double v[1024];
    size_t n = axis_count(t, a);
    for (size_t i = 0; i < n && i < 1024; ++i) {
        v[i] = axis_value(t, a, i);
    }
    dcm_values(f, keyword, v, n < 1024 ? n : 1024);
}

static void dcm_langname(FILE *f, const char *what, const char *stage)
{
    fprintf(f, "   LANGNAME \"%s", what);
    if (stage) {
        fputs(", life stage ", f);
        dct_tables_ascii_text(f, stage, true, false);
    }
    fputs("\"\n", f);
}

static void dcm_object(FILE *f, const dct_tables *t, const dct_labelmap *m, const ecu_object *o)
{
    const dct_labelmap_axis *ax = &m->axes[DCT_LABELMAP_AXIS_TORQUE], *ay = &m->axes[DCT_LABELMAP_AXIS_LIFE];
    const bool group = ax->kind == DCT_LABELMAP_AXIS_SHARED || (o->is_map && ay->kind == DCT_LABELMAP_AXIS_SHARED);
    if (o->is_map) {
        fprintf(f, "%s %s %zu %zu\n", group ? "GRUPPENKENNFELD" : "KENNFELD", o->name, t->level_count, t->life_count);
    } else {
        fprintf(f, "%s %s %zu\n", group ? "GRUPPENKENNLINIE" : "KENNLINIE", o->name, t->level_count);
    }
    if (ax->kind == DCT_LABELMAP_AXIS_SHARED) {
        fprintf(f, "*SSTX %s\n", ax->name);
    }
    if (o->is_map && ay->kind == DCT_LABELMAP_AXIS_SHARED) {
        fprintf(f, "*SSTY %s\n", ay->name);
    }
    char what[160];
    snprintf(what, sizeof what, "%s over input torque%s", dct_tables_variables[o->var].what,
             o->is_map ? " and clutch life" : "");
    dcm_langname(f, what, o->is_map ? NULL : stage_row(t, 0, o->stage)->stage);
    fprintf(f, "   EINHEIT_X \"%s\"\n", ax->unit);
    if (o->is_map) {
        fprintf(f, "   EINHEIT_Y \"%s\"\n", ay->unit);
    }
    fprintf(f, "   EINHEIT_W \"%s\"\n", m->outputs[o->id].unit);
    dcm_axis_values(f, "ST/X", t, DCT_LABELMAP_AXIS_TORQUE);
    double v[1024];
    const size_t nx = t->level_count < 1024 ? t->level_count : 1024;
    for (size_t i = 0; i < (o->is_map ? t->life_count : 1); ++i) {
        if (o->is_map) {
            char y[NUM_BUF];
            fprintf(f, "   ST/Y   %s\n", dct_tables_fmt_num(y, life_row(t, 0, i)->life_km));
        }
        for (size_t l = 0; l < nx; ++l) {
            v[l] = ecu_value(t, m, o, l, i);
        }
        dcm_values(f, "WERT", v, nx);
    }
    fputs("END\n\n", f);
}

bool dct_tables_dcm_body(FILE *f, const dct_tables *t)
{
    dct_labelmap m;
    dct_tables_labels(t, &m);
    fputs("KONSERVIERUNG_FORMAT 2.0\n\n", f);
    // DCM 2.0 has no keyword for provenance or limits: they are comment lines.
    comment_lines(f, t, "* ", false);
    fputs("*\n\n", f);
    for (int a = 0; a < DCT_LABELMAP_AXIS_COUNT; ++a) {
        const dct_labelmap_axis *x = &m.axes[a];
        if (x->kind != DCT_LABELMAP_AXIS_SHARED) {
            continue;
        }
        fprintf(f, "STUETZSTELLENVERTEILUNG %s %zu\n", x->name, axis_count(t, (dct_labelmap_axis_id)a));
        dcm_langname(f, axis_what[a], NULL);
        fprintf(f, "   EINHEIT_X \"%s\"\n", x->unit);
        dcm_axis_values(f, "ST/X", t, (dct_labelmap_axis_id)a);
        fputs("END\n\n", f);
    }
    ecu_object objects[MAX_OBJECTS];
    size_t n = ecu_objects(t, &m, objects);
    for (size_t k = 0; k < n; ++k) {
        dcm_object(f, t, &m, &objects[k]);
    }
    return true;
}

/* ---- CDFX (ASAM CDF 2.0) ----------------------------------------------- */

static void cdfx_element(FILE *f, int indent, const char *tag, const char *text)
{
    fprintf(f, "%*s<%s>", indent, "", tag);
    dct_tables_xml_text(f, text);
    fprintf(f, "</%s>\n", tag);
}

static void cdfx_axis_values(FILE *f, int indent, const dct_tables *t, dct_labelmap_axis_id a)
{
    char n[NUM_BUF];
    fprintf(f, "%*s<SW-VALUES-PHYS>\n", indent, "");
    for (size_t i = 0; i < axis_count(t, a); ++i) {
        fprintf(f, "%*s<V>%s</V>\n", indent + 2, "", dct_tables_fmt_num(n, axis_value(t, a, i)));
    }
    fprintf(f, "%*s</SW-VALUES-PHYS>\n", indent, "");
}

/// The change history CDF 2.0 keeps per instance: one CS-ENTRY (STATE, DATE, CSUS, REMARK)
/// whose remark paragraphs carry the provenance.
static void cdfx_history(FILE *f, const dct_tables *t)
{
    const dct_tables_provenance *p = &t->provenance;
    char line[512], s[NUM_BUF];
    fputs("            <SW-CS-HISTORY>\n              <CS-ENTRY>\n", f);
    cdfx_element(f, 16, "STATE", "prelimcalibrated");
    cdfx_element(f, 16, "DATE", p->created_utc);
    cdfx_element(f, 16, "CSUS", p->version); // who: the program and its version
    fputs("                <REMARK>\n", f);
    const struct {
        const char *key, *value;
    } paras[] = {
        {"problem", t->problem}, {"problem file", p->problem_path}, {"problem sha256", p->problem_sha256},
        {"method", t->method},   {"fidelity", t->fidelity},         {"smoothing", p->smoothing},
    };
    for (size_t i = 0; i < sizeof paras / sizeof paras[0]; ++i) {
        snprintf(line, sizeof line, "%s: %s", paras[i].key, dct_tables_str_or(paras[i].value, "none"));
        cdfx_element(f, 18, "P", line);
    }
    snprintf(line, sizeof line, "seed: %llu", (unsigned long long)t->seed);
    cdfx_element(f, 18, "P", line);
    snprintf(line, sizeof line, "reserve factor: %s", dct_tables_fmt_num(s, p->reserve_factor));
    cdfx_element(f, 18, "P", line);
    cdfx_element(f, 18, "P", "cost weights, references and limits per torque level: see the comment at the top");
    fputs("                </REMARK>\n              </CS-ENTRY>\n            </SW-CS-HISTORY>\n", f);
}

static void cdfx_axis_cont(FILE *f, const dct_tables *t, const dct_labelmap *m, dct_labelmap_axis_id a)
{
    const dct_labelmap_axis *x = &m->axes[a];
    fputs("              <SW-AXIS-CONT>\n", f);
    if (x->kind == DCT_LABELMAP_AXIS_SHARED) {
        cdfx_element(f, 16, "CATEGORY", "COM_AXIS");
        cdfx_element(f, 16, "UNIT-DISPLAY-NAME", x->unit);
        cdfx_element(f, 16, "SW-INSTANCE-REF", x->name);
    } else {
        cdfx_element(f, 16, "CATEGORY", "STD_AXIS");
        cdfx_element(f, 16, "UNIT-DISPLAY-NAME", x->unit);
        cdfx_axis_values(f, 16, t, a);
    }
    fputs("              </SW-AXIS-CONT>\n", f);
}

/// A MAP holds one VG per X (torque) point with the values over Y (life); a CURVE one V per X.
static void cdfx_object(FILE *f, const dct_tables *t, const dct_labelmap *m, const ecu_object *o)
{
    char what[192], n[NUM_BUF];
    fputs("          <SW-INSTANCE>\n", f);
    cdfx_element(f, 12, "SHORT-NAME", o->name);
    snprintf(what, sizeof what, "%s over input torque%s%s%.64s", dct_tables_variables[o->var].what,
             o->is_map ? " and clutch life" : ", life stage ", "", o->is_map ? "" : stage_row(t, 0, o->stage)->stage);
    cdfx_element(f, 12, "LONG-NAME", what);
    cdfx_element(f, 12, "CATEGORY", o->is_map ? "MAP" : "CURVE");
    fputs("            <SW-VALUE-CONT>\n", f);
    cdfx_element(f, 14, "UNIT-DISPLAY-NAME", m->outputs[o->id].unit);
    if (o->is_map) {
        fprintf(f,
                "              <SW-ARRAYSIZE>\n                <V>%zu</V>\n                <V>%zu</V>\n"
                "              </SW-ARRAYSIZE>\n",
                t->level_count, t->life_count);
    }
    fputs("              <SW-VALUES-PHYS>\n", f);
    for (size_t l = 0; l < t->level_count; ++l) {
        if (!o->is_map) {
            fprintf(f, "                <V>%s</V>\n", dct_tables_fmt_num(n, ecu_value(t, m, o, l, 0)));
            continue;
        }
        fputs("                <VG>\n", f);
        for (size_t i = 0; i < t->life_count; ++i) {
            fprintf(f, "                  <V>%s</V>\n", dct_tables_fmt_num(n, ecu_value(t, m, o, l, i)));
        }
        fputs("                </VG>\n", f);
    }
    fputs("              </SW-VALUES-PHYS>\n            </SW-VALUE-CONT>\n            <SW-AXIS-CONTS>\n", f);
    cdfx_axis_cont(f, t, m, DCT_LABELMAP_AXIS_TORQUE);
    if (o->is_map) {
        cdfx_axis_cont(f, t, m, DCT_LABELMAP_AXIS_LIFE);
    }
    fputs("            </SW-AXIS-CONTS>\n", f);
    cdfx_history(f, t);
    fputs("          </SW-INSTANCE>\n", f);
}

bool dct_tables_cdfx_body(FILE *f, const dct_tables *t)
{
    dct_labelmap m;
    dct_tables_labels(t, &m);
    fputs("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n", f);
    fputs("<!DOCTYPE MSRSW PUBLIC \"-//ASAM//DTD CALIBRATION DATA FORMAT:V2.0.0:LAI:IAI:XML:CDF200.XSD//EN\" "
          "\"cdf_v2.0.0.sl.dtd\">\n",
          f);
    fputs("<!--\n", f);
    comment_lines(f, t, "  ", true);
    fputs("-->\n<MSRSW>\n", f);
    cdfx_element(f, 2, "SHORT-NAME", "dctcal_calibration");
    cdfx_element(f, 2, "CATEGORY", "CDF20");
    fputs("  <SW-SYSTEMS>\n    <SW-SYSTEM>\n", f);
    cdfx_element(f, 6, "SHORT-NAME", t->problem);
    fputs("      <SW-INSTANCE-SPEC>\n        <SW-INSTANCE-TREE>\n", f);
    cdfx_element(f, 10, "SHORT-NAME", "calibration_maps");
    cdfx_element(f, 10, "CATEGORY", "NO_VCD");
    for (int a = 0; a < DCT_LABELMAP_AXIS_COUNT; ++a) {
        const dct_labelmap_axis *x = &m.axes[a];
        if (x->kind != DCT_LABELMAP_AXIS_SHARED) {
            continue;
        }
        fputs("          <SW-INSTANCE>\n", f);
        cdfx_element(f, 12, "SHORT-NAME", x->name);
        cdfx_element(f, 12, "LONG-NAME", axis_what[a]);
        cdfx_element(f, 12, "CATEGORY", "COM_AXIS");
        fputs("            <SW-VALUE-CONT>\n", f);
        cdfx_element(f, 14, "UNIT-DISPLAY-NAME", x->unit);
        cdfx_axis_values(f, 14, t, (dct_labelmap_axis_id)a);
        fputs("            </SW-VALUE-CONT>\n", f);
        cdfx_history(f, t);
        fputs("          </SW-INSTANCE>\n", f);
    }
    ecu_object objects[MAX_OBJECTS];
    size_t n = ecu_objects(t, &m, objects);
    for (size_t k = 0; k < n; ++k) {
        cdfx_object(f, t, &m, &objects[k]);
    }
    fputs("        </SW-INSTANCE-TREE>\n      </SW-INSTANCE-SPEC>\n    </SW-SYSTEM>\n  </SW-SYSTEMS>\n</MSRSW>\n", f);
    return true;
}
