// SPDX-License-Identifier: MIT
/// Calibration tables (docs/tables.md): the table set over input torque x life is written in
/// all four formats and read back here: the CSV by a small reader of our own, the DCM by a
/// block reader (KENNFELD sizes, axes, value counts, shared-axis references), the CDFX with
/// libxml2 (the ASAM CDF 2.0 structure MSRSW / SW-INSTANCE / MAP, CURVE, COM_AXIS /
/// SW-AXIS-CONTS / SW-CS-HISTORY) and xmllint. The label map's load errors, the hygiene
/// rules and the atomic writes are provoked one by one.
///
/// Precision: the emitters print 10 significant digits (DCT_TABLES_SIGNIFICANT_DIGITS), so
/// a value read back equals the source to half a unit in the 10th digit (relative 5e-10).
/// DCM/CDFX values are the source rounded to the label map's resolution (round half away
/// from zero to a multiple of it), then printed the same way.
#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>
#include <libxml/parser.h>
#include <libxml/tree.h>
#include <stdbool.h>
#include <string.h>

#include "check.h"
#include "dctcal/fsutil.h"
#include "dctcal/labelmap.h"
#include "dctcal/tables.h"
#include "tables_read.h"

enum {
    LEVELS = 3,
    STAGES = 3,
    LIFE = 7,
    REPORT = 32768
};

static const char *const SHA = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

/* ---- fixture: a table set with high-entropy values --------------------- */

typedef struct fixture {
    dct_tables_level levels[LEVELS];
    dct_tables_row stages[LEVELS * STAGES];
    dct_tables_row life[LEVELS * LIFE];
    dct_tables t;
} fixture;

static void fill_row(dct_tables_row *r, unsigned level, double rise, double pmax, double k)
{
    memset(r, 0, sizeof *r);
    r->level = level;
    r->rise_rate_bar_per_s = rise;
    r->max_pressure_bar = pmax;
    r->feasible = true;
    r->hub_speed_std_rpm = 3.817 + 0.7311 * k;
    r->stick_slip_count = (unsigned)k % 3u;
    r->friction_loss_j = 2417.3 + 91.37 * k;
    r->shift_time_s = 0.4381 + 0.0217 * k;
    r->terms.hub_speed_std = 0.1273 + 0.0131 * k;
    r->terms.stick_slip = 0.0419 * (double)((unsigned)k % 3u);
    r->terms.friction_loss = 0.2218 + 0.00917 * k;
    r->terms.shift_time = 0.1937 - 0.00413 * k;
    r->cost = r->terms.hub_speed_std + r->terms.stick_slip + r->terms.friction_loss + r->terms.shift_time;
    r->best_cost = r->cost / 1.0137; // 1.37 % above the best: inside both cost ratios
    r->best_rise_rate_bar_per_s = rise + 0.213;
    r->best_max_pressure_bar = pmax - 0.0917;
    r->reserve_pressure_bar = 2.183 + 0.611 * level;
    r->capacity_ratio = 1.25 * pmax / r->reserve_pressure_bar; // capacity is linear in pressure
    r->bounds.rise_rate_min_bar_per_s = 5.25;
    r->bounds.rise_rate_max_bar_per_s = 40.75;
    r->bounds.max_pressure_min_bar = 5.5;
    r->bounds.max_pressure_max_bar = 11.5;
}

static void fixture_init(fixture *fx)
{
    static const char *stage_names[STAGES] = {"early", "metaphase", "final"};
    static const double stage_rise[STAGES] = {18.91, 15.63, 12.37};
    static const double stage_pmax[STAGES] = {7.213, 8.047, 8.889};
    static const double life_km[LIFE] = {0.0, 50000.0, 100000.0, 150000.0, 200000.0, 250000.0, 300000.0};
    static const double life_rise[LIFE] = {18.91, 17.43, 16.07, 15.38, 14.62, 13.29, 12.37};
    static const double life_pmax[LIFE] = {7.213, 7.486, 7.752, 8.031, 8.317, 8.604, 8.889};
    static const char *life_label[LIFE] = {"early", "early \xc3\xa9\xff", "early, worn", NULL, "metaphase", "final",
                                           "final"};
    static const double torque_nm[LEVELS] = {83.7, 161.3, 238.9};
    memset(fx, 0, sizeof *fx);
    for (unsigned l = 0; l < LEVELS; ++l) {
        dct_tables_level *lv = &fx->levels[l];
        lv->input_torque_nm = torque_nm[l];
        lv->throttle = 0.3125 + 0.3125 * l;
        lv->ref_hub_speed_std_rpm = 11.37 + l;
        lv->ref_stick_slip_count = 1.0;
        lv->ref_friction_loss_j = 3123.0 * (1 + l);
        lv->ref_shift_time_s = 0.513;
        lv->max_friction_loss_j = 6217.0 * (1 + l);
        lv->max_shift_time_s = 1.137;
        for (int i = 0; i < STAGES; ++i) {
            dct_tables_row *r = &fx->stages[l * STAGES + (unsigned)i];
            fill_row(r, l, stage_rise[i] + 1.37 * l, stage_pmax[i] + 0.413 * l, 1.37 * i + l);
            r->stage = stage_names[i];
        }
        for (int i = 0; i < LIFE; ++i) {
            dct_tables_row *r = &fx->life[l * LIFE + (unsigned)i];
            fill_row(r, l, life_rise[i] + 1.37 * l, life_pmax[i] + 0.413 * l, 0.913 * i + l);
            r->life_km = life_km[i];
            r->stage = life_label[i];
        }
    }
    fx->life[6].stick_slip_count = 4;
    dct_tables *t = &fx->t;
    *t = dct_tables_default();
    t->problem = "sedan_dct6 \"1->2\" <&>";
    t->method = "grid";
    t->fidelity = "full";
    t->seed = 0x3e736088863897bfull;
    t->git_revision = "a1b2c3d";
    t->note = "made on bench, 2024 -- test\nsecond line";
    t->label_prefix = "DCT_K2";
    t->provenance.created_utc = "2026-12-17T08:30:00Z";
    t->provenance.version = "dctcal 0.1.0 (a1b2c3d)";
    t->provenance.problem_path = "problems/sedan_dct6.yaml";
    t->provenance.problem_sha256 = SHA;
    t->provenance.weight_hub_speed_std = 1.0;
    t->provenance.weight_stick_slip = 0.5;
    t->provenance.weight_friction_loss = 0.75;
    t->provenance.weight_shift_time = 0.25;
    t->provenance.weight_self_excitation = 0.125;
    t->provenance.weight_shuffle = 0.0625;
    t->provenance.reserve_factor = 1.25;
    t->provenance.smoothing_weight = 0.37;
    t->provenance.smoothing = "warm start from the neighbour, penalty on the change between neighbours";
    t->levels = fx->levels;
    t->level_count = LEVELS;
    t->stage_rows = fx->stages;
    t->stage_count = STAGES;
    t->life_rows = fx->life;
    t->life_count = LIFE;
}

/* ---- label map files --------------------------------------------------- */

/// The label map of the fixture: shared axes, limits and resolutions as in the default
/// problem's map (problems/sedan_dct6.labels.yaml), with the fixture's point counts.
static const char *const LABELS_YAML =
    "format: dctcal-label-map\n"
    "format_version: 1\n"
    "axes:\n"
    "  input_torque: {name: DCT_K2_InputTorque_Ax, unit: Nm, points: 3, kind: shared}\n"
    "  life:\n"
    "    name: DCT_K2_Life_Ax\n"
    "    unit: km\n"
    "    points: 7\n"
    "    kind: shared\n"
    "outputs:\n"
    "  rise_rate_map: {name: DCT_K2_RiseRate_Map, unit: bar/s, limits: [0.0, 100.0], resolution: 0.1}\n"
    "  max_pressure_map: {name: DCT_K2_MaxPressure_Map, unit: bar, limits: [0.0, 20.0], resolution: 0.01}\n"
    "  rise_rate_stage_curve: {name: 'DCT_K2_RiseRate_{stage}', unit: bar/s, limits: [0.0, 100.0], resolution: 0.1}\n"
    "  max_pressure_stage_curve: {name: 'DCT_K2_MaxPressure_{stage}', unit: bar, limits: [0.0, 20.0], "
    "resolution: 0.01}\n";

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f) {
        perror(path);
        exit(2);
    }
    fputs(text, f);
    fclose(f);
}

/// Loads `text` as a label map from dir/name; returns the status, message in msg.
static dct_status load_text(const char *dir, const char *text, dct_labelmap *m, char *msg, size_t size)
{
    char path[256];
    join(path, sizeof path, dir, "labels.yaml");
    write_text(path, text);
    return dct_labelmap_load(path, m, msg, size);
}

/// LABELS_YAML with the first `from` replaced by `to`.
static const char *labels_with(const char *from, const char *to)
{
    static char buf[4096];
    const char *at = strstr(LABELS_YAML, from);
    if (!at) {
        fprintf(stderr, "fixture: '%s' not in the label map\n", from);
        exit(2);
    }
    snprintf(buf, sizeof buf, "%.*s%s%s", (int)(at - LABELS_YAML), LABELS_YAML, to, at + strlen(from));
    return buf;
}

/// The value DCM/CDFX must hold: the source at the map's resolution.
static double at_resolution(double v, double resolution)
{
    return round(v / resolution) * resolution;
}

/* ---- the four files read back ------------------------------------------ */

static const char *const stage_names[STAGES] = {"early", "metaphase", "final"};

static void check_csv(const char *text, const fixture *fx)
{
    static csv_table c;
    CHECK(csv_read(text, &c));
    CHECK(c.rows == LEVELS * (STAGES + LIFE));
    CHECK_STR_CONTAINS(text, "# problem_sha256: 0123456789abcdef");
    CHECK_STR_CONTAINS(text, "# created_utc: 2026-12-17T08:30:00Z");
    CHECK_STR_CONTAINS(text, "# level 2: input_torque_nm 238.9");
    for (int r = 0; r < c.rows && r < CSV_ROWS; ++r) {
        bool is_stage = r < LEVELS * STAGES;
        const dct_tables_row *row = is_stage ? &fx->stages[r] : &fx->life[r - LEVELS * STAGES];
        CHECK(strcmp(c.cell[r][csv_col(&c, "kind")], is_stage ? "stage" : "life") == 0);
        CHECK_NEAR(csv_num(&c, r, "level"), row->level, 0.0);
        CHECK_NEAR(csv_num(&c, r, "input_torque_nm"), fx->levels[row->level].input_torque_nm, 1e-9);
        const struct {
            const char *col;
            double v;
        } cols[] = {{"rise_rate_bar_per_s", row->rise_rate_bar_per_s},
                    {"max_pressure_bar", row->max_pressure_bar},
                    {"cost", row->cost},
                    {"best_cost", row->best_cost},
                    {"best_rise_rate_bar_per_s", row->best_rise_rate_bar_per_s},
                    {"best_max_pressure_bar", row->best_max_pressure_bar},
                    {"reserve_pressure_bar", row->reserve_pressure_bar},
                    {"capacity_ratio", row->capacity_ratio},
                    {"friction_loss_J", row->friction_loss_j},
                    {"max_pressure_max_bar", row->bounds.max_pressure_max_bar}};
        for (size_t k = 0; k < sizeof cols / sizeof cols[0]; ++k) {
            CHECK_NEAR(csv_num(&c, r, cols[k].col), cols[k].v, printed_tol(cols[k].v));
        }
    }
}

/// A DCM map or curve against the fixture: sizes, axes, value counts and values.
static void check_dcm_object(const dcm_file *d, const fixture *fx, const char *name, bool is_map, bool rise, int stage,
                             bool shared, double resolution)
{
    const dcm_block *b = dcm_find(d, name);
    if (!b) {
        CHECK(b != NULL);
        return;
    }
    const char *kind = is_map ? (shared ? "GRUPPENKENNFELD" : "KENNFELD") : (shared ? "GRUPPENKENNLINIE" : "KENNLINIE");
    CHECK(strcmp(b->kind, kind) == 0);
    CHECK(b->dims[0] == LEVELS && b->nx == LEVELS);
    CHECK(strcmp(b->unit_x, "Nm") == 0 && strcmp(b->unit_w, rise ? "bar/s" : "bar") == 0);
    for (int l = 0; l < LEVELS && l < b->nx; ++l) {
        CHECK_NEAR(b->x[l], fx->levels[l].input_torque_nm, printed_tol(b->x[l]));
    }
    if (is_map) {
        CHECK(b->dims[1] == LIFE && b->ny == LIFE && b->nw == LEVELS * LIFE);
        CHECK(strcmp(b->unit_y, "km") == 0);
        for (int j = 0; j < LIFE; ++j) {
            CHECK(b->wert_per_y[j] == LEVELS);
            CHECK_NEAR(b->y[j], fx->life[j].life_km, 0.0);
        }
    } else {
        CHECK(b->ny == 0 && b->nw == LEVELS);
    }
    // The shared axes are referenced by name and hold the same points.
    const char *refs[2] = {b->sstx, b->ssty};
    for (int a = 0; a < (is_map ? 2 : 1); ++a) {
        CHECK(shared == (refs[a][0] != '\0'));
        if (!shared) {
            continue;
        }
        const dcm_block *ax = dcm_find(d, refs[a]);
        CHECK(ax && strcmp(ax->kind, "STUETZSTELLENVERTEILUNG") == 0);
        const double *mine = a == 0 ? b->x : b->y;
        for (int i = 0; ax && i < ax->nx && i < (a == 0 ? b->nx : b->ny); ++i) {
            CHECK_NEAR(ax->x[i], mine[i], 0.0);
        }
        CHECK(ax && ax->nx == (a == 0 ? LEVELS : LIFE) && ax->dims[0] == ax->nx);
    }
    for (int l = 0; l < LEVELS; ++l) {
        for (int j = 0; j < (is_map ? LIFE : 1); ++j) {
            const dct_tables_row *r = is_map ? &fx->life[l * LIFE + j] : &fx->stages[l * STAGES + stage];
            double v = rise ? r->rise_rate_bar_per_s : r->max_pressure_bar;
            double want = resolution > 0.0 ? at_resolution(v, resolution) : v;
            CHECK_NEAR(b->w[j * LEVELS + l], want, printed_tol(want));
        }
    }
}

static void check_dcm(const char *text, const fixture *fx, bool shared)
{
    static dcm_file d;
    CHECK(dcm_read(text, &d));
    CHECK(d.header_ok);
    CHECK(d.count == (shared ? 2 : 0) + 2 + 2 * STAGES);
    CHECK(strstr(text, "Cost") == NULL); // costs go to CSV/JSON only
    CHECK_STR_CONTAINS(d.comments, "* problem sha256  0123456789abcdef0123456789abcdef");
    CHECK_STR_CONTAINS(d.comments, "* created         2026-12-17T08:30:00Z");
    CHECK_STR_CONTAINS(d.comments, "* version         dctcal 0.1.0 (a1b2c3d)");
    CHECK_STR_CONTAINS(d.comments, "* cost weights    hub_speed_std 1.0, stick_slip 0.5, friction_loss 0.75");
    CHECK_STR_CONTAINS(d.comments, "* level 1         input torque 161.3 N m");
    CHECK_STR_CONTAINS(d.comments, "* reserve factor  1.25");
    CHECK_STR_CONTAINS(d.comments, "* smoothing       weight 0.37: warm start");
    CHECK_STR_CONTAINS(d.comments, "* seed            4500046592156932031");
    double rr = shared ? 0.1 : 0.0, rp = shared ? 0.01 : 0.0;
    check_dcm_object(&d, fx, "DCT_K2_RiseRate_Map", true, true, 0, shared, rr);
    check_dcm_object(&d, fx, "DCT_K2_MaxPressure_Map", true, false, 0, shared, rp);
    char name[64];
    for (int s = 0; s < STAGES; ++s) {
        snprintf(name, sizeof name, "DCT_K2_RiseRate_%s", stage_names[s]);
        check_dcm_object(&d, fx, name, false, true, s, shared, rr);
        snprintf(name, sizeof name, "DCT_K2_MaxPressure_%s", stage_names[s]);
        check_dcm_object(&d, fx, name, false, false, s, shared, rp);
    }
}

/// The CS-ENTRY of an instance names the date and the problem's hash.
static void check_cdfx_history(xmlNode *inst)
{
    char buf[256];
    xmlNode *entry = xml_child(xml_child(inst, "SW-CS-HISTORY"), "CS-ENTRY");
    CHECK(entry != NULL);
    CHECK(strcmp(xml_text_of(entry, "DATE", buf, sizeof buf), "2026-12-17T08:30:00Z") == 0);
    CHECK(strcmp(xml_text_of(entry, "STATE", buf, sizeof buf), "prelimcalibrated") == 0);
    CHECK_STR_CONTAINS(xml_text_of(entry, "REMARK", buf, sizeof buf), SHA);
}

/// One SW-AXIS-CONT: a COM_AXIS reference that resolves, or a STD_AXIS with the points.
static void check_cdfx_axis(xmlNode *tree, xmlNode *cont, const double *points, int n, bool shared)
{
    char buf[256];
    double v[MAXV];
    CHECK(strcmp(xml_text_of(cont, "CATEGORY", buf, sizeof buf), shared ? "COM_AXIS" : "STD_AXIS") == 0);
    xmlNode *values = xml_child(cont, "SW-VALUES-PHYS");
    if (shared) {
        xmlNode *axis = cdfx_instance(tree, xml_text_of(cont, "SW-INSTANCE-REF", buf, sizeof buf));
        CHECK(axis && strcmp(xml_text_of(axis, "CATEGORY", buf, sizeof buf), "COM_AXIS") == 0);
        values = xml_child(xml_child(axis, "SW-VALUE-CONT"), "SW-VALUES-PHYS");
    }
    CHECK(xml_values(values, v, MAXV) == n);
    for (int i = 0; i < n; ++i) {
        CHECK_NEAR(v[i], points[i], printed_tol(points[i]));
    }
}

static void check_cdfx_object(xmlNode *tree, const fixture *fx, const char *name, bool is_map, bool rise, int stage,
                              bool shared, double resolution)
{
    char buf[256];
    double v[MAXV], torque[LEVELS], life[LIFE];
    xmlNode *inst = cdfx_instance(tree, name);
    if (!inst) {
        CHECK(inst != NULL);
        return;
    }
    for (int l = 0; l < LEVELS; ++l) {
        torque[l] = fx->levels[l].input_torque_nm;
    }
    for (int j = 0; j < LIFE; ++j) {
        life[j] = fx->life[j].life_km;
    }
    CHECK(strcmp(xml_text_of(inst, "CATEGORY", buf, sizeof buf), is_map ? "MAP" : "CURVE") == 0);
    xmlNode *cont = xml_child(inst, "SW-VALUE-CONT");
    CHECK(strcmp(xml_text_of(cont, "UNIT-DISPLAY-NAME", buf, sizeof buf), rise ? "bar/s" : "bar") == 0);
    xmlNode *phys = xml_child(cont, "SW-VALUES-PHYS");
    xmlNode *axes = xml_child(inst, "SW-AXIS-CONTS");
    CHECK(xml_count(axes, "SW-AXIS-CONT") == (is_map ? 2 : 1));
    xmlNode *ax = xml_child(axes, "SW-AXIS-CONT");
    check_cdfx_axis(tree, ax, torque, LEVELS, shared);
    if (is_map) {
        double size[2];
        CHECK(xml_values(xml_child(cont, "SW-ARRAYSIZE"), size, 2) == 2 && size[0] == LEVELS && size[1] == LIFE);
        CHECK(xml_count(phys, "VG") == LEVELS && xml_count(phys, "V") == 0);
        for (ax = ax->next; ax && ax->type != XML_ELEMENT_NODE; ax = ax->next) {
        }
        check_cdfx_axis(tree, ax, life, LIFE, shared);
    } else {
        CHECK(xml_values(phys, v, MAXV) == LEVELS);
    }
    int l = 0;
    for (xmlNode *vg = phys ? phys->children : NULL; is_map && vg; vg = vg->next) {
        if (vg->type != XML_ELEMENT_NODE) {
            continue;
        }
        CHECK(xml_values(vg, v, MAXV) == LIFE); // one VG per X (torque) point, the values over Y (life)
        for (int j = 0; j < LIFE && l < LEVELS; ++j) {
            const dct_tables_row *r = &fx->life[l * LIFE + j];
            double want = rise ? r->rise_rate_bar_per_s : r->max_pressure_bar;
            want = resolution > 0.0 ? at_resolution(want, resolution) : want;
            CHECK_NEAR(v[j], want, printed_tol(want));
        }
        ++l;
    }
    for (l = 0; !is_map && l < LEVELS; ++l) {
        const dct_tables_row *r = &fx->stages[l * STAGES + stage];
        double want = rise ? r->rise_rate_bar_per_s : r->max_pressure_bar;
        want = resolution > 0.0 ? at_resolution(want, resolution) : want;
        CHECK_NEAR(v[l], want, printed_tol(want));
    }
    check_cdfx_history(inst);
}

/// xmllint --noout: well-formed XML (the DTD is not shipped; --noout does not need it).
static void check_xmllint(const char *path)
{
    if (access("/usr/bin/xmllint", X_OK) != 0) {
        fprintf(stderr, "note: /usr/bin/xmllint not installed, well-formedness checked by libxml2 only\n");
        return;
    }
    pid_t pid = fork();
    if (pid == 0) {
        execl("/usr/bin/xmllint", "xmllint", "--noout", "--nonet", path, (char *)NULL);
        _exit(127);
    }
    int status = 0;
    CHECK(pid > 0 && waitpid(pid, &status, 0) == pid);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

static void check_cdfx(const char *path, const fixture *fx, bool shared)
{
    check_xmllint(path);
    xmlDoc *doc = xmlReadFile(path, NULL, XML_PARSE_NONET);
    CHECK(doc != NULL);
    xmlNode *root = doc ? xmlDocGetRootElement(doc) : NULL;
    char buf[256];
    CHECK(root && strcmp((const char *)root->name, "MSRSW") == 0);
    CHECK(strcmp(xml_text_of(root, "CATEGORY", buf, sizeof buf), "CDF20") == 0);
    xmlNode *system = xml_child(xml_child(root, "SW-SYSTEMS"), "SW-SYSTEM");
    xmlNode *tree = xml_child(xml_child(system, "SW-INSTANCE-SPEC"), "SW-INSTANCE-TREE");
    CHECK(tree != NULL);
    CHECK(strcmp(xml_text_of(system, "SHORT-NAME", buf, sizeof buf), "sedan_dct6 \"1->2\" <&>") == 0);
    CHECK(xml_count(tree, "SW-INSTANCE") == (shared ? 2 : 0) + 2 + 2 * STAGES);
    double rr = shared ? 0.1 : 0.0, rp = shared ? 0.01 : 0.0;
    check_cdfx_object(tree, fx, "DCT_K2_RiseRate_Map", true, true, 0, shared, rr);
    check_cdfx_object(tree, fx, "DCT_K2_MaxPressure_Map", true, false, 0, shared, rp);
    char name[64];
    for (int s = 0; s < STAGES; ++s) {
        snprintf(name, sizeof name, "DCT_K2_RiseRate_%s", stage_names[s]);
        check_cdfx_object(tree, fx, name, false, true, s, shared, rr);
        snprintf(name, sizeof name, "DCT_K2_MaxPressure_%s", stage_names[s]);
        check_cdfx_object(tree, fx, name, false, false, s, shared, rp);
    }
    if (shared) {
        check_cdfx_history(cdfx_instance(tree, "DCT_K2_Life_Ax"));
    }
    xmlFreeDoc(doc);
}

static void check_json(const char *text, const fixture *fx)
{
    json_error_t err;
    json_t *root = json_loads(text, 0, &err);
    CHECK(root != NULL);
    json_t *prov = json_object_get(root, "provenance");
    CHECK(json_is_string(json_object_get(prov, "problem_sha256")) &&
          strcmp(json_string_value(json_object_get(prov, "problem_sha256")), SHA) == 0);
    CHECK_NEAR(json_real_value(json_object_get(json_object_get(prov, "weights"), "friction_loss")), 0.75, 0.0);
    CHECK(strcmp(json_string_value(json_object_get(prov, "created_utc")), "2026-12-17T08:30:00Z") == 0);
    json_t *levels = json_object_get(root, "levels");
    CHECK(json_array_size(levels) == LEVELS);
    CHECK_NEAR(json_real_value(json_object_get(json_array_get(levels, 1), "input_torque_nm")), 161.3, 1e-12);
    CHECK_NEAR(json_real_value(json_object_get(json_array_get(levels, 2), "max_friction_loss_J")), 3 * 6217.0, 0.0);
    CHECK(json_array_size(json_object_get(root, "stages")) == LEVELS * STAGES);
    json_t *life = json_object_get(root, "life");
    CHECK(json_array_size(life) == LEVELS * LIFE);
    for (size_t k = 0; k < LEVELS * LIFE; ++k) { // full precision, not the resolution
        json_t *r = json_array_get(life, k);
        CHECK_NEAR(json_real_value(json_object_get(r, "rise_rate_bar_per_s")), fx->life[k].rise_rate_bar_per_s,
                   printed_tol(fx->life[k].rise_rate_bar_per_s));
        CHECK_NEAR(json_real_value(json_object_get(r, "best_cost")), fx->life[k].best_cost,
                   printed_tol(fx->life[k].best_cost));
        CHECK(json_integer_value(json_object_get(r, "level")) == (json_int_t)fx->life[k].level);
    }
    CHECK(json_array_size(json_object_get(root, "warnings")) == 0);
    json_decref(root);
}

static void tables_should_write_maps_that_read_back_in_all_four_formats(void)
{
    for (int shared = 1; shared >= 0; --shared) {
        fixture fx;
        fixture_init(&fx);
        char dir[64], path[256], msg[512], report[REPORT];
        make_temp_dir(dir, sizeof dir);
        dct_labelmap m;
        CHECK(load_text(dir, LABELS_YAML, &m, msg, sizeof msg) == DCT_OK);
        fx.t.labels = shared ? &m : NULL; // NULL: the default map, standard axes, full precision
        CHECK(dct_tables_write_all(&fx.t, dir, report, sizeof report) == DCT_OK);
        CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
        char *text;
        join(path, sizeof path, dir, DCT_TABLES_CSV_NAME);
        check_csv(text = read_text(path), &fx);
        free(text);
        join(path, sizeof path, dir, DCT_TABLES_DCM_NAME);
        check_dcm(text = read_text(path), &fx, shared);
        free(text);
        join(path, sizeof path, dir, DCT_TABLES_CDFX_NAME);
        check_cdfx(path, &fx, shared);
        join(path, sizeof path, dir, DCT_TABLES_JSON_NAME);
        check_json(text = read_text(path), &fx);
        free(text);
        if (getenv("DCTCAL_TEST_KEEP")) { // to look at the files: DCTCAL_TEST_KEEP=1 build/tests/test_tables
            printf("kept %s\n", dir);
        } else {
            remove_tree(dir);
        }
    }
}

/* ---- the label map ----------------------------------------------------- */

static void labelmap_should_load_the_default_problems_map(void)
{
    dct_labelmap m;
    char msg[512];
    CHECK(dct_labelmap_load(DCTCAL_SOURCE_DIR "/problems/sedan_dct6.labels.yaml", &m, msg, sizeof msg) == DCT_OK);
    CHECK(strcmp(msg, "") == 0);
    CHECK(m.axes[DCT_LABELMAP_AXIS_TORQUE].point_count == 3 && m.axes[DCT_LABELMAP_AXIS_LIFE].point_count == 13);
    CHECK(m.axes[DCT_LABELMAP_AXIS_TORQUE].kind == DCT_LABELMAP_AXIS_SHARED);
    CHECK(m.axes[DCT_LABELMAP_AXIS_LIFE].kind == DCT_LABELMAP_AXIS_SHARED);
    const dct_labelmap_output *rr = &m.outputs[DCT_LABELMAP_RISE_RATE_MAP];
    CHECK(rr->has_limits && rr->min == 0.0 && rr->max == 100.0 && rr->resolution == 0.1);
    CHECK(strcmp(rr->name, "DCT_K2_RiseRate_Map") == 0 && strcmp(rr->unit, "bar/s") == 0);
    const dct_labelmap_output *mp = &m.outputs[DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE];
    CHECK(mp->has_limits && mp->max == 20.0 && mp->resolution == 0.01);
    char name[DCT_LABELMAP_NAME_MAX + 1];
    CHECK(dct_labelmap_output_name(&m, DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE, "final", name, sizeof name));
    CHECK(strcmp(name, "DCT_K2_MaxPressure_final") == 0);
    // Rounding to the resolution: half away from zero, to the nearest multiple.
    CHECK_NEAR(dct_labelmap_quantize(rr, 12.36), 12.4, 1e-12);
    CHECK_NEAR(dct_labelmap_quantize(rr, 12.34), 12.3, 1e-12);
    CHECK_NEAR(dct_labelmap_quantize(mp, 7.2134), 7.21, 1e-12);

    // The default map: names from the prefix, standard axes, no limits, full precision.
    dct_labelmap_default("DCT_K3", &m);
    CHECK(strcmp(m.outputs[DCT_LABELMAP_RISE_RATE_MAP].name, "DCT_K3_RiseRate_Map") == 0);
    CHECK(strcmp(m.axes[DCT_LABELMAP_AXIS_LIFE].name, "DCT_K3_Life_Ax") == 0);
    CHECK(m.axes[DCT_LABELMAP_AXIS_LIFE].kind == DCT_LABELMAP_AXIS_STANDARD);
    CHECK(!m.outputs[DCT_LABELMAP_MAX_PRESSURE_MAP].has_limits &&
          m.outputs[DCT_LABELMAP_MAX_PRESSURE_MAP].resolution == 0.0);
    CHECK_NEAR(dct_labelmap_quantize(&m.outputs[DCT_LABELMAP_MAX_PRESSURE_MAP], 7.2134567891), 7.2134567891, 0.0);
    dct_labelmap_free(&m);
    dct_labelmap_free(NULL);
}

static void labelmap_should_reject_bad_files_with_file_line_key(void)
{
    char dir[64], msg[512], want[512];
    make_temp_dir(dir, sizeof dir);
    dct_labelmap m;
    const struct {
        const char *from, *to, *message;
    } cases[] = {
        // YAML syntax: an unclosed flow mapping.
        {"  input_torque: {name: DCT_K2_InputTorque_Ax, unit: Nm, points: 3, kind: shared}\n",
         "  input_torque: {name: DCT_K2_InputTorque_Ax, unit: Nm\n", "YAML syntax:"},
        {"    kind: shared\n", "    kind: shared\n    colour: red\n", ":10: key 'axes.life.colour': unknown"},
        {"    unit: km\n", "", ":5: key 'axes.life.unit': missing"},
        {"    points: 7\n", "    points: 7.5\n", "key 'axes.life.points': value '7.5'"},
        {"    kind: shared\n", "    kind: sharred\n",
         ":9: key 'axes.life.kind': value 'sharred': expected standard or shared"},
        {"unit: bar/s, limits: [0.0, 100.0]", "unit: bar/min, limits: [0.0, 100.0]",
         ":11: key 'outputs.rise_rate_map.unit': value 'bar/min': expected one of 'bar/s'"},
        {"limits: [0.0, 20.0], resolution: 0.01}\n  rise", "limits: [20.0, 0.0], resolution: 0.01}\n  rise",
         ":12: key 'outputs.max_pressure_map.limits[1]': value '0.0': expected a maximum above the minimum"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [0.0, 100.0], resolution: -0.1}\n  max",
         ":11: key 'outputs.rise_rate_map.resolution': value '-0.1': expected a number from 1e-9 to 1e6"},
        // a step so fine that value / step overflows, or so coarse that every value stores as 0
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "resolution: 1e-307}\n  max",
         ":11: key 'outputs.rise_rate_map.resolution': value '1e-307': expected a number from 1e-9 to 1e6"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "resolution: 1e300}\n  max",
         ":11: key 'outputs.rise_rate_map.resolution': value '1e300': expected a number from 1e-9 to 1e6"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [0.0, 1.0e999], resolution: 0.1}\n  max",
         "key 'outputs.rise_rate_map.limits"},
        {"'DCT_K2_RiseRate_{stage}'", "DCT_K2_RiseRate_early",
         ":13: key 'outputs.rise_rate_stage_curve.name': value "
         "'DCT_K2_RiseRate_early': expected a label name of [A-Za-z_][A-Za-z0-9_.]* holding {stage} once"},
        {"name: DCT_K2_MaxPressure_Map", "name: DCT_K2_RiseRate_Map",
         ":12: key 'outputs.max_pressure_map.name': value 'DCT_K2_RiseRate_Map': expected a name other than that of "
         "outputs.rise_rate_map.name"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [0.0], resolution: 0.1}\n  max",
         "key 'outputs.rise_rate_map.limits': expected exactly 2 entries [min, max]"},
        {"format_version: 1\n", "format_version: 2\n", ":2: key 'format_version': value '2': expected 1"},
        // The problem file's number grammar: no hex (strtod read 0x10 as 16), no signed zero (the
        // tables printed "physical limits -0.0"), no leading zero in a count (libcyaml read 07 as
        // octal 7, 010 as 8).
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [0.0, 100.0], resolution: 0x10}\n  max",
         ":11: key 'outputs.rise_rate_map.resolution': value '0x10': expected a number from 1e-9 to 1e6"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [-0, 100.0], resolution: 0.1}\n  max",
         ":11: key 'outputs.rise_rate_map.limits[0]': value '-0': expected a finite decimal number"},
        {"limits: [0.0, 100.0], resolution: 0.1}\n  max", "limits: [0x0, 100.0], resolution: 0.1}\n  max",
         ":11: key 'outputs.rise_rate_map.limits[0]': value '0x0': expected a finite decimal number"},
        {"    points: 7\n", "    points: 010\n", ":8: key 'axes.life.points': value '010': expected a whole number"},
        {"    points: 7\n", "    points: 0x7\n", ":8: key 'axes.life.points': value '0x7': expected a whole number"},
        {"format_version: 1\n", "format_version: 0x1\n", ":2: key 'format_version': value '0x1': expected 1"},
        {"format_version: 1\n", "format_version: 1\nformat: dctcal-label-map\n", ":3: key 'format': repeated"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        memset(msg, 0, sizeof msg);
        CHECK(load_text(dir, labels_with(cases[i].from, cases[i].to), &m, msg, sizeof msg) == DCT_ERR_VALUE);
        snprintf(want, sizeof want, "%s/labels.yaml", dir);
        CHECK(strncmp(msg, want, strlen(want)) == 0); // FILE first
        CHECK_STR_CONTAINS(msg, cases[i].message);
        CHECK(strchr(msg, '\n') == NULL); // one line
        // On failure the map is the default one.
        CHECK(strcmp(m.outputs[DCT_LABELMAP_RISE_RATE_MAP].name, "DCT_RiseRate_Map") == 0);
    }
    CHECK(load_text(dir, "", &m, msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "empty: expected a YAML mapping");
    char path[256];
    join(path, sizeof path, dir, "missing.yaml");
    CHECK(dct_labelmap_load(path, &m, msg, sizeof msg) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(msg, "cannot open the label map");
    remove_tree(dir);
}

static void write_should_refuse_a_table_the_label_map_does_not_fit(void)
{
    fixture fx;
    fixture_init(&fx);
    char dir[64], out[128], msg[512], report[REPORT];
    make_temp_dir(dir, sizeof dir);
    join(out, sizeof out, dir, "calibration");
    dct_labelmap m;

    // Wrong point count: the ECU's life axis has 13 points, the table 7.
    CHECK(load_text(dir, labels_with("    points: 7\n", "    points: 13\n"), &m, msg, sizeof msg) == DCT_OK);
    fx.t.labels = &m;
    CHECK(dct_tables_write_all(&fx.t, out, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "axis life (DCT_K2_Life_Ax) has 13 points, the tables 7 life points, expected equal");
    CHECK(!exists(out)); // nothing written, no directory

    // A value outside the physical limits (checked as written, at the resolution).
    CHECK(load_text(dir,
                    labels_with("limits: [0.0, 20.0], resolution: 0.01}\n  rise",
                                "limits: [0.0, 8.5], resolution: 0.01}\n  rise"),
                    &m, msg, sizeof msg) == DCT_OK);
    CHECK(dct_tables_write_all(&fx.t, out, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "error: level 0 (83.7 N m) life row 6 (300000.0 km): max_pressure_bar = 8.889 (written "
                               "8.89) is outside the physical limits [0.0, 8.5] bar of DCT_K2_MaxPressure_Map");
    CHECK(!exists(out));
    char path[256];
    join(path, sizeof path, dir, "x.cdfx");
    CHECK(dct_tables_write_cdfx(&fx.t, path, report, sizeof report) == DCT_ERR_VALUE);
    CHECK(!exists(path));
    // On the limit after rounding: 8.889 -> 8.89 is above 8.889, so a limit of 8.889 refuses it too.
    CHECK(load_text(dir,
                    labels_with("limits: [0.0, 20.0], resolution: 0.01}\n  rise",
                                "limits: [0.0, 10.0], resolution: 0.01}\n  rise"),
                    &m, msg, sizeof msg) == DCT_OK);
    fx.life[2 * LIFE + 6].max_pressure_bar = 9.996; // written 10.0: inside
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    fx.life[2 * LIFE + 6].max_pressure_bar = 10.004; // above the limit as computed
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);

    // A step with no multiple inside a row's bounds (the maximum pressure's lower bound is the
    // torque-capacity reserve, a hard constraint): rounding one step inward would cross the
    // other bound, 7.213 bar in [7.1, 7.45] would be written 5.0. Refused, nothing written.
    fixture_init(&fx);
    CHECK(load_text(dir,
                    labels_with("limits: [0.0, 20.0], resolution: 0.01}\n  rise",
                                "limits: [0.0, 20.0], resolution: 2.5}\n  rise"),
                    &m, msg, sizeof msg) == DCT_OK);
    fx.t.labels = &m;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK); // every row holds 7.5 or 10
    fx.life[0].bounds.max_pressure_min_bar = 7.1;
    fx.life[0].bounds.max_pressure_max_bar = 7.45;
    CHECK(dct_tables_write_all(&fx.t, out, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report,
                       "error: level 0 (83.7 N m) life row 0 (0.0 km): max_pressure_bar = 7.213 is written 5.0 "
                       "at the resolution 2.5 bar of DCT_K2_MaxPressure_Map, outside its bounds [7.1, 7.45] bar");
    CHECK(!exists(out));
    remove_tree(dir);
}

/* ---- SHA-256 ----------------------------------------------------------- */

static void sha256_should_match_the_fips_180_2_vectors(void)
{
    char dir[64], path[256], hex[65];
    make_temp_dir(dir, sizeof dir);
    join(path, sizeof path, dir, "abc.txt");
    write_text(path, "abc"); // FIPS 180-2, appendix B.1
    CHECK(dct_file_sha256(path, hex) == DCT_OK);
    CHECK(strcmp(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad") == 0);
    write_text(path, "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"); // appendix B.2
    CHECK(dct_file_sha256(path, hex) == DCT_OK);
    CHECK(strcmp(hex, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1") == 0);
    join(path, sizeof path, dir, "missing");
    CHECK(dct_file_sha256(path, hex) == DCT_ERR_IO && hex[0] == '\0');
    remove_tree(dir);
}

/* ---- hygiene: errors --------------------------------------------------- */

static void check_should_reject_nan_and_write_nothing(void)
{
    fixture fx;
    fixture_init(&fx);
    fx.life[3].friction_loss_j = NAN;
    char dir[64], out[128], path[256], report[REPORT];
    make_temp_dir(dir, sizeof dir);
    join(out, sizeof out, dir, "calibration");

    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(
        report, "error: level 0 (83.7 N m) life row 3 (150000.0 km): friction_loss_J = nan, expected a finite number");
    CHECK(dct_tables_write_all(&fx.t, out, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "nothing written");
    CHECK(!exists(out)); // not even the directory
    static const char *names[] = {"x.csv", "x.json", "x.dcm", "x.cdfx"};
    dct_status (*const writers[])(const dct_tables *, const char *, char *, size_t) = {
        dct_tables_write_csv, dct_tables_write_json, dct_tables_write_dcm, dct_tables_write_cdfx};
    for (int i = 0; i < 4; ++i) { // each emitter refuses on its own too
        join(path, sizeof path, dir, names[i]);
        CHECK(writers[i](&fx.t, path, report, sizeof report) == DCT_ERR_VALUE);
        CHECK(!exists(path));
        CHECK_STR_CONTAINS(report, "not written: the hygiene check failed");
    }
    CHECK(count_temporaries(dir) == 0);

    fixture_init(&fx);
    fx.stages[2].terms.shift_time = INFINITY;
    fx.life[2 * LIFE + 4].best_cost = NAN;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "level 0 (83.7 N m) stage row 2 'final': cost_shift_time = inf");
    CHECK_STR_CONTAINS(report, "level 2 (238.9 N m) life row 4 (200000.0 km): best_cost = nan");
    remove_tree(dir);
}

static void check_should_reject_values_outside_their_bounds(void)
{
    fixture fx;
    fixture_init(&fx);
    fx.stages[1].max_pressure_bar = 11.93;
    char report[REPORT];
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "error: level 0 (83.7 N m) stage row 1 'metaphase': max_pressure_bar = 11.93 is outside "
                               "its bounds [5.5, 11.5] bar");

    fixture_init(&fx);
    fx.life[LIFE + 5].rise_rate_bar_per_s = 4.87;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "level 1 (161.3 N m) life row 5 (250000.0 km): rise_rate_bar_per_s = 4.87 is outside");

    fixture_init(&fx);
    fx.life[2].bounds.rise_rate_min_bar_per_s = 41.5; // min > max
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "expected min < max");

    fixture_init(&fx);
    fx.life[1].shift_time_s = -0.013;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "shift_time_s = -0.013, expected >= 0");

    // The best cost any search found cannot exceed the table's cost at the same entry.
    fixture_init(&fx);
    fx.life[4].best_cost = fx.life[4].cost * 1.0001;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "life row 4 (200000.0 km): best_cost = ");
    CHECK_STR_CONTAINS(report, "expected the lowest cost found (<= cost)");
}

static void check_should_enforce_the_torque_capacity_reserve(void)
{
    fixture fx;
    fixture_init(&fx);
    char report[REPORT];
    fx.life[LIFE + 3].capacity_ratio = 1.2; // reserve factor 1.25
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "error: level 1 (161.3 N m) life row 3 (150000.0 km): capacity_ratio = 1.2 is below the "
                               "reserve factor 1.25");
    // On an infeasible row it is a warning next to the infeasibility.
    fx.life[LIFE + 3].feasible = false;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "warning: level 1 (161.3 N m) life row 3 (150000.0 km): capacity_ratio = 1.2 is below");
    CHECK_STR_CONTAINS(report, "the calibration is marked infeasible (feasible = 0)");
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 2 warning(s)");
    // Exactly on the reserve, up to round-off: accepted.
    fixture_init(&fx);
    fx.life[LIFE + 3].capacity_ratio = 1.25 * (1.0 - 1e-12);
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
}

static void check_should_reject_bad_levels_and_axes(void)
{
    fixture fx;
    char report[REPORT];
    fixture_init(&fx);
    fx.t.level_count = 0;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "levels: none given, expected at least one input-torque level");

    fixture_init(&fx);
    fx.levels[2].input_torque_nm = 161.3;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "input torque not strictly increasing at level 2: 161.3 N m after 161.3 N m");

    fixture_init(&fx);
    fx.levels[1].throttle = 1.25;
    fx.levels[0].ref_friction_loss_j = 0.0;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "level 1: throttle = 1.25, expected a number in [0, 1]");
    CHECK_STR_CONTAINS(report, "level 0: ref_friction_loss_J = 0.0, expected a finite number > 0");

    fixture_init(&fx);
    fx.stages[STAGES + 1].stage = "final";
    fx.life[LIFE + 2].level = 2;
    fx.life[2 * LIFE + 3].life_km = 150001.0;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "level 1 stage row 1: stage = 'final', expected 'metaphase'");
    CHECK_STR_CONTAINS(report, "level 1 (161.3 N m) life row 2 (100000.0 km): level = 2, expected 1");
    CHECK_STR_CONTAINS(report, "level 2 life row 3: life_km = 150001.0, expected 150000.0 km");

    fixture_init(&fx);
    fx.t.life_count = 6;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "error: life rows: 6 life points, expected at least 7");
    CHECK_STR_CONTAINS(report, "life axis spans 0.0 .. 250000.0 km, expected it to span 0.0 .. 300000.0 km");

    fixture_init(&fx);
    for (int l = 0; l < LEVELS; ++l) {
        fx.life[l * LIFE + 4].life_km = 150000.0; // repeats the previous point
    }
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "life axis not strictly increasing at life row 4: 150000.0 km after 150000.0 km");

    fixture_init(&fx);
    fx.life[0].life_km = 1250.0;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "life axis spans 1250.0 .. 300000.0 km");
}

static void check_should_reject_bad_provenance_and_stage_names(void)
{
    fixture fx;
    fixture_init(&fx);
    char report[REPORT];
    fx.t.fidelity = "medium";
    for (int l = 0; l < LEVELS; ++l) {
        fx.stages[l * STAGES + 1].stage = "meta phase";
        fx.stages[l * STAGES + 2].stage = "early";
    }
    fx.t.label_prefix = "9DCT";
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "fidelity = 'medium', expected \"fast\" or \"full\"");
    CHECK_STR_CONTAINS(report, "stage row 1: stage = 'meta phase', expected a name of [A-Za-z0-9_]+");
    CHECK_STR_CONTAINS(report, "stage row 2: stage 'early' repeats stage row 0");
    CHECK_STR_CONTAINS(report, "label_prefix = '9DCT'");
    CHECK_STR_CONTAINS(report, "check: 4 error(s), 0 warning(s)");

    fixture_init(&fx);
    fx.t.stage_count = 0;
    fx.t.problem = "";
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "stage rows: none given");
    CHECK_STR_CONTAINS(report, "problem name is missing");

    fixture_init(&fx);
    fx.t.provenance.problem_sha256 = "BA7816BF";
    fx.t.provenance.created_utc = NULL;
    fx.t.provenance.reserve_factor = 0.9;
    fx.t.provenance.weight_shuffle = -0.5;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(report, "provenance: problem_sha256 = 'BA7816BF', expected 64 lower-case hex digits");
    CHECK_STR_CONTAINS(report, "provenance: created_utc is missing");
    CHECK_STR_CONTAINS(report, "provenance: reserve_factor = 0.9, expected a finite number >= 1.0");
    CHECK_STR_CONTAINS(report, "provenance: weight_shuffle = -0.5, expected a finite number >= 0.0");

    // An infeasible calibration is written, with a warning.
    fixture_init(&fx);
    fx.life[2].feasible = false;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report,
                       "warning: level 0 (83.7 N m) life row 2 (100000.0 km): the calibration is marked infeasible");

    // A tiny report buffer is truncated, never overrun.
    char tiny[16];
    CHECK(dct_tables_check(&fx.t, tiny, sizeof tiny) == DCT_OK);
    CHECK(strlen(tiny) == sizeof tiny - 1);
    CHECK(dct_tables_check(&fx.t, NULL, 0) == DCT_OK);
}

/* ---- hygiene: warnings ------------------------------------------------- */

static void check_should_name_the_bound_an_optimum_lies_on(void)
{
    fixture fx;
    fixture_init(&fx);
    char dir[64], path[256], report[REPORT];
    // Range 11.5 - 7.2 = 4.3 bar: "on the bound" within 0.043 bar; 7.213 is 0.013 above.
    fx.life[0].bounds.max_pressure_min_bar = 7.2;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "warning: level 0 (83.7 N m) life row 0 (0.0 km): max_pressure_bar = 7.213 at its lower "
                               "bound 7.2 bar (search bound)");
    // The same bound, when it is the torque-capacity reserve's pressure, is named as such.
    fx.life[0].reserve_pressure_bar = 7.2;
    fx.life[0].capacity_ratio = 1.25 * 7.213 / 7.2;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "max_pressure_bar = 7.213 at its lower bound 7.2 bar (torque-capacity reserve)");
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 1 warning(s)");
    // Range 4.4 bar, limit 0.044 bar; 7.213 is 0.113 above 7.1: not on the bound.
    fx.life[0].bounds.max_pressure_min_bar = 7.1;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");

    // An upper bound of a stage row: 15.11 against 15.2, range 9.95 bar/s, limit 0.0995.
    fixture_init(&fx);
    fx.stages[2 * STAGES + 2].bounds.rise_rate_max_bar_per_s = 15.2;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "warning: level 2 (238.9 N m) stage row 2 'final': rise_rate_bar_per_s = 15.11 at its "
                               "upper bound 15.2 bar/s (search bound)");
    // The warnings travel into the JSON and the DCM/CDFX comments.
    make_temp_dir(dir, sizeof dir);
    CHECK(dct_tables_write_all(&fx.t, dir, report, sizeof report) == DCT_OK);
    join(path, sizeof path, dir, DCT_TABLES_JSON_NAME);
    char *json = read_text(path);
    CHECK(json &&
          strstr(json, "\"warnings\": [\n    \"level 2 (238.9 N m) stage row 2 'final': rise_rate_bar_per_s") != NULL);
    join(path, sizeof path, dir, DCT_TABLES_DCM_NAME);
    char *dcm = read_text(path);
    CHECK(dcm &&
          strstr(dcm, "* warning: level 2 (238.9 N m) stage row 2 'final': rise_rate_bar_per_s = 15.11") != NULL);
    join(path, sizeof path, dir, DCT_TABLES_CDFX_NAME);
    char *cdfx = read_text(path);
    CHECK(cdfx && strstr(cdfx, "  warning: level 2 (238.9 N m) stage row 2 'final'") != NULL);
    free(json);
    free(dcm);
    free(cdfx);
    remove_tree(dir);
}

static void check_should_warn_on_more_than_one_reversal(void)
{
    fixture fx;
    fixture_init(&fx);
    char report[REPORT];
    // Level 1: 20.28, 18.80, 17.44, ... falling; 19.1 at 100 000 km turns up, 16.75 down again.
    fx.life[LIFE + 2].rise_rate_bar_per_s = 19.1;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report,
                       "warning: level 1 (161.3 N m): curve rise_rate_bar_per_s vs life_km reverses direction 2 "
                       "times, expected at most 1: at 50000.0 km (falling -> rising), 100000.0 km (rising -> "
                       "falling)");
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 1 warning(s)");
    // One reversal is allowed: only the last point turns up.
    fixture_init(&fx);
    fx.life[LIFE + 6].rise_rate_bar_per_s = 15.0;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
    // Ties are not reversals: a flat stretch is monotonic.
    fixture_init(&fx);
    fx.life[3].max_pressure_bar = fx.life[2].max_pressure_bar;
    fx.life[5].max_pressure_bar = fx.life[4].max_pressure_bar;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
    // A turn smaller than the map's stored step (0.1 bar/s) is no reversal: 18.80 -> 18.83
    // both store as 18.8. Without a label map (full precision) it is one, then a second.
    fixture_init(&fx);
    fx.life[LIFE + 2].rise_rate_bar_per_s = fx.life[LIFE + 1].rise_rate_bar_per_s + 0.03;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "reverses direction 2 times");
    char dir[256], msg[512];
    make_temp_dir(dir, sizeof dir);
    dct_labelmap m;
    CHECK(load_text(dir, LABELS_YAML, &m, msg, sizeof msg) == DCT_OK);
    fx.t.labels = &m;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
    // Stored values stay inside the row's bounds: a floor of 7.4924 bar (off the 0.01 grid) is
    // written 7.50, not 7.49. Level 0 then reads 7.50, 7.50, 7.60, 7.55, 7.50, 7.45, 7.40 as
    // stored (one reversal); at full precision 7.503, 7.4924, 7.60 ... turns twice.
    fixture_init(&fx);
    const double pmax[LIFE] = {7.503, 7.4924, 7.60, 7.55, 7.50, 7.45, 7.40};
    for (int i = 0; i < LIFE; ++i) fx.life[i].max_pressure_bar = pmax[i];
    fx.life[1].bounds.max_pressure_min_bar = 7.4924;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "curve max_pressure_bar vs life_km reverses direction 2 times");
    fx.t.labels = &m;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK(strstr(report, "max_pressure_bar vs life_km reverses") == NULL);
    remove_tree(dir);
}

static void check_should_warn_on_jump_between_neighbours(void)
{
    fixture fx;
    fixture_init(&fx);
    // Range 11.5 - 5.5 = 6 bar, limit 1.5 bar; 8.317 -> 9.893 is 1.576 bar, still rising.
    fx.life[5].max_pressure_bar = 9.893;
    fx.life[6].max_pressure_bar = 9.951;
    char report[REPORT];
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report,
                       "warning: level 0 (83.7 N m): curve max_pressure_bar vs life_km jumps between life "
                       "200000.0 km and 250000.0 km: 8.317 -> 9.893 bar, more than 25 % of the variable's range "
                       "(limit 1.5 bar)");
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 1 warning(s)");
    fx.life[5].max_pressure_bar = 8.317 + 1.499; // just under the limit
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
}

static void check_should_warn_when_the_table_costs_more_than_the_best(void)
{
    fixture fx;
    fixture_init(&fx);
    char report[REPORT];
    // One entry 10.1 % above its best cost (limit 10 %).
    fx.life[2].cost = fx.life[2].best_cost * 1.101;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "warning: level 0 (83.7 N m) life row 2 (100000.0 km): cost = ");
    CHECK_STR_CONTAINS(report, "expected at most 1.1 x");
    fx.life[2].cost = fx.life[2].best_cost * 1.099;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK(strstr(report, "x best_cost") == NULL);
    // Stage rows too.
    fx.stages[STAGES].cost = fx.stages[STAGES].best_cost * 1.2;
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "level 1 (161.3 N m) stage row 0 'early': cost = ");

    // Summed over a level's life rows: every entry 5 % above its best (< 10 %), the sum too (> 3 %).
    fixture_init(&fx);
    for (int i = 0; i < LIFE; ++i) {
        fx.life[2 * LIFE + i].cost = fx.life[2 * LIFE + i].best_cost * 1.05;
    }
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "warning: level 2 (238.9 N m): the life rows' summed cost ");
    CHECK_STR_CONTAINS(report, "expected at most 1.03 x");
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 1 warning(s)");
    for (int i = 0; i < LIFE; ++i) {
        fx.life[2 * LIFE + i].cost = fx.life[2 * LIFE + i].best_cost * 1.029;
    }
    CHECK(dct_tables_check(&fx.t, report, sizeof report) == DCT_OK);
    CHECK_STR_CONTAINS(report, "check: 0 error(s), 0 warning(s)");
}

/* ---- atomicity --------------------------------------------------------- */

static void write_should_fail_cleanly_when_target_is_a_directory(void)
{
    fixture fx;
    fixture_init(&fx);
    char dir[64], path[256], report[REPORT];
    make_temp_dir(dir, sizeof dir);

    // The first file cannot be renamed into place: nothing is written.
    join(path, sizeof path, dir, DCT_TABLES_CSV_NAME);
    CHECK(mkdir(path, 0700) == 0);
    CHECK(dct_tables_write_all(&fx.t, dir, report, sizeof report) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(report, "calibration.csv not written");
    CHECK_STR_CONTAINS(report, "not attempted: calibration.cdfx");
    CHECK(count_temporaries(dir) == 0);
    join(path, sizeof path, dir, DCT_TABLES_JSON_NAME);
    CHECK(!exists(path));
    remove_tree(dir);

    // The third fails: the two before it are complete, the last is not attempted.
    make_temp_dir(dir, sizeof dir);
    join(path, sizeof path, dir, DCT_TABLES_DCM_NAME);
    CHECK(mkdir(path, 0700) == 0);
    CHECK(dct_tables_write_all(&fx.t, dir, report, sizeof report) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(report, "calibration.dcm not written");
    CHECK_STR_CONTAINS(report, "the 2 file(s) written before it are complete");
    CHECK(count_temporaries(dir) == 0);
    join(path, sizeof path, dir, DCT_TABLES_CSV_NAME);
    char *csv_text = read_text(path);
    static csv_table csv;
    CHECK(csv_text && csv_read(csv_text, &csv) && csv.rows == LEVELS * (STAGES + LIFE));
    join(path, sizeof path, dir, DCT_TABLES_JSON_NAME);
    char *json = read_text(path);
    CHECK(json && strstr(json, "\n}\n") != NULL);
    join(path, sizeof path, dir, DCT_TABLES_CDFX_NAME);
    CHECK(!exists(path));
    free(csv_text);
    free(json);

    // A single emitter over a directory fails the same way and leaves no temporary.
    join(path, sizeof path, dir, DCT_TABLES_DCM_NAME);
    CHECK(dct_tables_write_dcm(&fx.t, path, report, sizeof report) == DCT_ERR_IO);
    CHECK(count_temporaries(dir) == 0);

    // A directory that cannot hold a temporary file at all.
    join(path, sizeof path, dir, "missing/calibration.csv");
    CHECK(dct_tables_write_csv(&fx.t, path, report, sizeof report) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(report, "cannot create a temporary file");
    remove_tree(dir);
}

/// A value on a decimal bound that is a multiple of the resolution is written as that bound, not
/// one step inside: k * step carries the step's binary rounding (9.6 = 96 x 0.1 computes as
/// 9.600000000000001, above the bound 9.6). Every bound d / 10 and d / 100 up to 100 is tried at
/// both ends; a value between two multiples still rounds to the nearer, and a bound that is no
/// multiple still steps inward.
static void stored_value_should_keep_a_bound_that_is_a_multiple(void)
{
    static const double steps[] = {0.1, 0.01, 0.05, 0.5};
    unsigned wrong = 0;
    for (size_t s = 0; s < sizeof steps / sizeof steps[0]; ++s) {
        for (int k = 1; k <= 1000; ++k) {
            double step = steps[s], b = (double)k / (step == 0.01 ? 100.0 : step == 0.05 ? 20.0 : 1.0 / step);
            if (dct_labelmap_stored(step, b, b, b + 10.0) != b) ++wrong;        // on the lower bound
            if (dct_labelmap_stored(step, b, b - 10.0 * step, b) != b) ++wrong; // on the upper bound
        }
    }
    CHECK(wrong == 0);
    CHECK(dct_labelmap_stored(0.1, 9.6, 5.0, 9.6) == 9.6);
    CHECK_NEAR(dct_labelmap_stored(0.1, 7.26, 5.0, 9.6), 7.3, 1e-12);
    CHECK_NEAR(dct_labelmap_stored(0.1, 9.64, 5.0, 9.64), 9.6, 1e-12); // 9.7 would cross 9.64
    CHECK_NEAR(dct_labelmap_stored(0.1, 3.16, 3.16, 8.0), 3.2, 1e-12); // 3.1 would cross 3.16
}

int main(void)
{
    stored_value_should_keep_a_bound_that_is_a_multiple();
    tables_should_write_maps_that_read_back_in_all_four_formats();
    labelmap_should_load_the_default_problems_map();
    labelmap_should_reject_bad_files_with_file_line_key();
    write_should_refuse_a_table_the_label_map_does_not_fit();
    sha256_should_match_the_fips_180_2_vectors();
    check_should_reject_nan_and_write_nothing();
    check_should_reject_values_outside_their_bounds();
    check_should_enforce_the_torque_capacity_reserve();
    check_should_reject_bad_levels_and_axes();
    check_should_reject_bad_provenance_and_stage_names();
    check_should_name_the_bound_an_optimum_lies_on();
    check_should_warn_on_more_than_one_reversal();
    check_should_warn_on_jump_between_neighbours();
    check_should_warn_when_the_table_costs_more_than_the_best();
    write_should_fail_cleanly_when_target_is_a_directory();
    xmlCleanupParser();
    return check_report("test_tables");
}
