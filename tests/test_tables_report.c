// SPDX-License-Identifier: MIT
/// The calibration's pictures and report (dctcal/tables_report.h, docs/report.md): a
/// table set of 3 torque levels x 13 life points x 3 stages with made-up but consistent
/// numbers (one plant formula gives the rows and the evaluations) is drawn and reported
/// into a temporary folder; the PNGs are checked by signature and mode, the HTML is
/// parsed back with libxml2's HTML parser and every map entry, picture and escape is
/// compared with what went in.
#include <dirent.h>
#include <errno.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <libxml/HTMLparser.h>
#include <libxml/tree.h>

#include "check.h"
#include "dctcal/fsutil.h"
#include "dctcal/tables_report.h"

enum {
    LEVELS = 3,
    LIFE = 13,
    STAGES = 3,
    GRID_RR = 9,
    GRID_PM = 7,
    EVALS = GRID_RR * GRID_PM + 2 // the grid and two failed runs
};

/// The capacity of the on-coming clutch per bar and per unit friction coefficient, N m.
#define CAPACITY_NM_PER_BAR_PER_MU 420.0
#define RESERVE_FACTOR             1.2
#define PM_PROBLEM_MIN_BAR         2.5
#define PM_MAX_BAR                 9.0
#define RR_MIN_BAR_PER_S           5.0
#define RR_MAX_BAR_PER_S           40.0
#define MAX_SHIFT_TIME_S           0.9
#define PROBLEM_NAME               "demo <b>&\"x' `id` @T $L"
#define PROBLEM_NAME_ESCAPED       "demo &lt;b&gt;&amp;&quot;x&#39; `id` @T $L"

static const double torque_nm[LEVELS] = {95.5, 162.25, 231.75};
static const double throttle[LEVELS] = {0.35, 0.65, 0.95};
static const char *const stage_names[STAGES] = {"early", "metaphase", "final"};
static const double stage_life_km[STAGES] = {0.0, 150000.0, 300000.0};

typedef struct fixture {
    dct_tables_level levels[LEVELS];
    dct_tables_row stage_rows[LEVELS * STAGES];
    dct_tables_row life_rows[LEVELS * LIFE];
    dct_eval evals[STAGES][LEVELS][EVALS];
    dct_tables t;
} fixture;

/* ---- the made-up plant: one formula for rows and evaluations ------------ */

static double mu_at(double life_km)
{
    return 0.138 - 6.2e-8 * life_km;
}

static double reserve_bar(double torque, double life_km)
{
    return RESERVE_FACTOR * torque / (CAPACITY_NM_PER_BAR_PER_MU * mu_at(life_km));
}

static double pm_lower_bar(double torque, double life_km)
{
    double r = reserve_bar(torque, life_km);
    return r > PM_PROBLEM_MIN_BAR ? r : PM_PROBLEM_MIN_BAR;
}

/// Above the loss of every table entry (at most 7.4 J per N m here): the table is feasible.
static double max_loss_j(double torque)
{
    return 7.6 * torque;
}

/// Shift time, friction loss and hub std of a calibration: a faster rise shortens the
/// slip (less loss) and shakes the hub more.
static void plant(double torque, double life_km, double rr, double pm, double *time_s, double *loss_j, double *std_rpm)
{
    *time_s = 0.18 + 5.2 / rr + 0.0004 * torque + 2e-7 * life_km - 0.01 * (pm - 3.0);
    *loss_j = torque * 9.5 * *time_s * (1.0 + 0.04 * pm);
    *std_rpm = 2.5 + 0.42 * rr + 0.35 * pm * pm * (1.0 + 1e-6 * life_km);
}

static double cost_of(const dct_tables_level *lv, double std, double loss, double time, unsigned slips,
                      dct_tables_cost_terms *terms)
{
    terms->hub_speed_std = 0.4 * std / lv->ref_hub_speed_std_rpm;
    terms->stick_slip = 0.04 * slips;
    terms->friction_loss = 0.3 * loss / lv->ref_friction_loss_j;
    terms->shift_time = 0.3 * time / lv->ref_shift_time_s;
    return terms->hub_speed_std + terms->stick_slip + terms->friction_loss + terms->shift_time;
}

/// The table values: rise rate falling along life, maximum pressure a margin above its
/// lower bound (level 1 runs into the torque-capacity reserve from the 5th point on).
static void table_values(size_t l, size_t i, double life_km, double *rr, double *pm)
{
    double T = torque_nm[l];
    *rr = 12.5 + 0.052 * T - 1.35e-5 * life_km * (1.0 + 0.002 * T);
    double margin = l == 1 ? 0.30 * (i < 4 ? 1.0 - (double)i / 4.0 : 0.0) : (l == 0 ? 0.42 : 0.31);
    *pm = pm_lower_bar(T, life_km) + margin;
}

static void fill_row(dct_tables_row *r, size_t l, size_t i, double life_km, const dct_tables_level *lv)
{
    memset(r, 0, sizeof *r);
    double T = torque_nm[l];
    r->life_km = life_km;
    r->level = (unsigned)l;
    table_values(l, i, life_km, &r->rise_rate_bar_per_s, &r->max_pressure_bar);
    plant(T, life_km, r->rise_rate_bar_per_s, r->max_pressure_bar, &r->shift_time_s, &r->friction_loss_j,
          &r->hub_speed_std_rpm);
    r->stick_slip_count = (unsigned)((i + l) % 4 == 0);
    r->feasible = true;
    r->cost = cost_of(lv, r->hub_speed_std_rpm, r->friction_loss_j, r->shift_time_s, r->stick_slip_count, &r->terms);
    // Level 2 at 225 000 km costs 1.125 x its best: the one entry above the 1.10 limit.
    double ratio = (l == 2 && i == 9) ? 1.125 : 1.0 + 0.013 + 0.002 * (double)(i % 3);
    r->best_cost = r->cost / ratio;
    r->best_rise_rate_bar_per_s = r->rise_rate_bar_per_s + 0.37 * sin(1.3 * (double)i + (double)l);
    double best_pm = r->max_pressure_bar + 0.11 * cos(0.9 * (double)i + (double)l);
    r->best_max_pressure_bar = best_pm > pm_lower_bar(T, life_km) ? best_pm : pm_lower_bar(T, life_km) + 0.01;
    r->reserve_pressure_bar = reserve_bar(T, life_km);
    // On the reserve bound the ratio is the reserve factor by definition (no round-off).
    r->capacity_ratio = r->max_pressure_bar == r->reserve_pressure_bar
                            ? RESERVE_FACTOR
                            : r->max_pressure_bar * CAPACITY_NM_PER_BAR_PER_MU * mu_at(life_km) / T;
    r->bounds.rise_rate_min_bar_per_s = RR_MIN_BAR_PER_S;
    r->bounds.rise_rate_max_bar_per_s = RR_MAX_BAR_PER_S;
    r->bounds.max_pressure_min_bar = pm_lower_bar(T, life_km);
    r->bounds.max_pressure_max_bar = PM_MAX_BAR;
}

/// Every evaluation of a stage's search at one level: a grid over the bounds, two runs
/// that did not synchronise.
static void fill_evals(dct_eval *out, const dct_tables_level *lv, size_t l, double life_km)
{
    double T = torque_nm[l], lo = pm_lower_bar(T, life_km);
    size_t n = 0;
    for (int a = 0; a < GRID_RR; ++a) {
        for (int b = 0; b < GRID_PM; ++b) {
            dct_eval *e = &out[n++];
            memset(e, 0, sizeof *e);
            e->x[0] = RR_MIN_BAR_PER_S + (RR_MAX_BAR_PER_S - RR_MIN_BAR_PER_S) * a / (GRID_RR - 1);
            e->x[1] = lo + (PM_MAX_BAR - lo) * b / (GRID_PM - 1);
            plant(T, life_km, e->x[0], e->x[1], &e->shift_time_s, &e->friction_loss_j, &e->hub_speed_std_rpm);
            dct_tables_cost_terms terms;
            e->cost = cost_of(lv, e->hub_speed_std_rpm, e->friction_loss_j, e->shift_time_s, 0, &terms);
            e->g[0] = e->friction_loss_j - lv->max_friction_loss_j;
            e->g[1] = e->shift_time_s - lv->max_shift_time_s;
            e->feasible = e->g[0] <= 0.0 && e->g[1] <= 0.0;
            e->status = DCT_OK;
        }
    }
    for (int k = 0; k < 2; ++k) {
        dct_eval *e = &out[n++];
        memset(e, 0, sizeof *e);
        e->x[0] = 5.5 + k;
        e->x[1] = lo;
        e->hub_speed_std_rpm = e->friction_loss_j = e->shift_time_s = NAN;
        e->cost = 1e3;
        e->status = DCT_ERR_NOT_SYNCED;
        snprintf(e->reason, sizeof e->reason, "did not synchronise");
    }
}

static void fixture_init(fixture *fx)
{
    memset(fx, 0, sizeof *fx);
    for (size_t l = 0; l < LEVELS; ++l) {
        dct_tables_level *lv = &fx->levels[l];
        lv->input_torque_nm = torque_nm[l];
        lv->throttle = throttle[l];
        lv->ref_hub_speed_std_rpm = 14.0;
        lv->ref_stick_slip_count = 1.0;
        lv->ref_friction_loss_j = 4.1 * torque_nm[l];
        lv->ref_shift_time_s = 0.5;
        lv->max_friction_loss_j = max_loss_j(torque_nm[l]);
        lv->max_shift_time_s = MAX_SHIFT_TIME_S;
        for (size_t i = 0; i < LIFE; ++i) {
            dct_tables_row *r = &fx->life_rows[l * LIFE + i];
            fill_row(r, l, i, 25000.0 * (double)i, lv);
            r->stage = i < 4 ? "early" : (i < 9 ? "metaphase" : "final");
        }
        for (size_t s = 0; s < STAGES; ++s) {
            size_t i = (size_t)(stage_life_km[s] / 25000.0);
            dct_tables_row *r = &fx->stage_rows[l * STAGES + s];
            fill_row(r, l, i, stage_life_km[s], lv);
            r->stage = stage_names[s];
            fill_evals(fx->evals[s][l], lv, l, stage_life_km[s]);
        }
    }
    dct_tables *t = &fx->t;
    *t = dct_tables_default();
    t->problem = PROBLEM_NAME;
    t->method = "grid";
    t->fidelity = "full";
    t->seed = 18446744073709551557ull;
    t->git_revision = "a1b2c3d";
    t->note = "test <note>";
    t->label_prefix = "DCT_K2";
    t->provenance.created_utc = "2026-12-17T08:30:00Z";
    t->provenance.version = "dctcal 0.13.0 (a1b2c3d)";
    t->provenance.problem_path = "problems/demo & <test>.yaml";
    t->provenance.problem_sha256 = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
    t->provenance.weight_hub_speed_std = 0.4;
    t->provenance.weight_stick_slip = 0.04;
    t->provenance.weight_friction_loss = 0.3;
    t->provenance.weight_shift_time = 0.3;
    t->provenance.weight_self_excitation = 0.0;
    t->provenance.weight_shuffle = 0.0;
    t->provenance.reserve_factor = RESERVE_FACTOR;
    t->provenance.smoothing_weight = 0.05;
    t->provenance.smoothing = "warm start from the neighbour, penalty on the change between neighbours";
    t->levels = fx->levels;
    t->level_count = LEVELS;
    t->stage_rows = fx->stage_rows;
    t->stage_count = STAGES;
    t->life_rows = fx->life_rows;
    t->life_count = LIFE;
}

/* ---- files --------------------------------------------------------------- */

static unsigned char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    unsigned char *buf = NULL;
    size_t cap = 0, n = 0;
    for (;;) {
        if (n + 65536 > cap) {
            cap = 2 * cap + 65536;
            unsigned char *b = realloc(buf, cap + 1);
            if (!b) break;
            buf = b;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    fclose(f);
    if (buf) buf[n] = '\0';
    *size = n;
    return buf;
}

static bool is_png_0644(const char *path)
{
    size_t n = 0;
    unsigned char *b = read_all(path, &n);
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    bool png = b && n > 8 && memcmp(b, sig, 8) == 0;
    free(b);
    struct stat st;
    bool mode = stat(path, &st) == 0 && S_ISREG(st.st_mode) && (st.st_mode & 07777) == 0644;
    if (!png || !mode) fprintf(stderr, "%s: png %d, mode %o\n", path, png, (unsigned)(st.st_mode & 07777));
    return png && mode;
}

/// Entries in dir (".", ".." excluded).
static int entry_count(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));) n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    closedir(d);
    return n;
}

static int b64_value(char c)
{
    const char *abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char *p = c ? strchr(abc, c) : NULL;
    return p ? (int)(p - abc) : -1;
}

/// Decodes RFC 4648 base64 (padding required); NULL on a malformed text.
static unsigned char *b64_decode(const char *s, size_t *size)
{
    size_t len = strlen(s);
    if (len % 4) return NULL;
    unsigned char *out = malloc(len / 4 * 3 + 1);
    size_t n = 0;
    for (size_t i = 0; out && i < len; i += 4) {
        int v[4];
        for (size_t k = 0; k < 4; ++k) v[k] = s[i + k] == '=' && i + 4 == len && k >= 2 ? 0 : b64_value(s[i + k]);
        if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[3] < 0) {
            free(out);
            return NULL;
        }
        unsigned w = (unsigned)(v[0] << 18 | v[1] << 12 | v[2] << 6 | v[3]);
        out[n++] = (unsigned char)(w >> 16);
        if (s[i + 2] != '=') out[n++] = (unsigned char)(w >> 8);
        if (s[i + 3] != '=') out[n++] = (unsigned char)w;
    }
    *size = n;
    return out;
}

/* ---- the HTML tree --------------------------------------------------------- */

static xmlNode *find_element(xmlNode *n, const char *name, const char *id)
{
    for (; n; n = n->next) {
        if (n->type == XML_ELEMENT_NODE && strcmp((const char *)n->name, name) == 0) {
            xmlChar *v = id ? xmlGetProp(n, (const xmlChar *)"id") : NULL;
            bool match = !id || (v && strcmp((const char *)v, id) == 0);
            xmlFree(v);
            if (match) return n;
        }
        xmlNode *c = find_element(n->children, name, id);
        if (c) return c;
    }
    return NULL;
}

static void collect(xmlNode *n, const char *name, xmlNode **out, size_t *count, size_t max)
{
    for (; n; n = n->next) {
        if (n->type == XML_ELEMENT_NODE && strcmp((const char *)n->name, name) == 0 && *count < max) {
            out[(*count)++] = n;
        }
        collect(n->children, name, out, count, max);
    }
}

/// The data rows of a map table: rows with td cells, in order; their td cells.
static size_t map_cells(xmlNode *table, xmlNode *cells[LEVELS][LIFE + 1], size_t counts[LEVELS])
{
    xmlNode *rows[64];
    size_t n = 0, data = 0;
    collect(table->children, "tr", rows, &n, 64);
    for (size_t k = 0; k < n && data < LEVELS; ++k) {
        counts[data] = 0;
        collect(rows[k]->children, "td", cells[data], &counts[data], LIFE + 1);
        if (counts[data] > 0) ++data;
    }
    return data;
}

/// A value printed with 4 significant digits: within half a unit of the 4th digit.
static bool printed_4_digits(const char *text, double v)
{
    char *end;
    double got = strtod(text, &end);
    double unit = pow(10.0, floor(log10(fabs(v))) - 3.0);
    return end != text && fabs(got - v) <= 0.5 * unit * (1.0 + 1e-9);
}

static void check_map(xmlDoc *doc, const fixture *fx, const char *id, bool rise_rate)
{
    xmlNode *table = find_element(xmlDocGetRootElement(doc), "table", id);
    CHECK(table != NULL);
    if (!table) return;
    xmlNode *cells[LEVELS][LIFE + 1];
    size_t counts[LEVELS] = {0};
    CHECK(map_cells(table, cells, counts) == LEVELS);
    for (size_t l = 0; l < LEVELS; ++l) {
        CHECK(counts[l] == LIFE);
        for (size_t i = 0; i < LIFE && i < counts[l]; ++i) {
            const dct_tables_row *r = &fx->life_rows[l * LIFE + i];
            xmlChar *text = xmlNodeGetContent(cells[l][i]);
            bool ok = printed_4_digits((const char *)text, rise_rate ? r->rise_rate_bar_per_s : r->max_pressure_bar);
            if (!ok) fprintf(stderr, "%s level %zu life %zu: '%s'\n", id, l, i, (const char *)text);
            CHECK(ok);
            xmlFree(text);
            // Findings by construction: level 1 sits on the reserve bound from point 4 on;
            // level 2 at point 9 costs 1.125 x its best; no other entry has one.
            bool on_reserve = !rise_rate && l == 1 && i >= 4, costly = l == 2 && i == 9;
            xmlChar *cls = xmlGetProp(cells[l][i], (const xmlChar *)"class");
            xmlChar *title = xmlGetProp(cells[l][i], (const xmlChar *)"title");
            bool warned = cls && strstr((const char *)cls, "warn");
            CHECK(warned == (on_reserve || costly));
            CHECK((title != NULL) == (on_reserve || costly));
            if (on_reserve && title) CHECK_STR_CONTAINS((const char *)title, "torque-capacity reserve");
            if (costly && title) CHECK_STR_CONTAINS((const char *)title, "1.125 x the best cost");
            xmlFree(cls);
            xmlFree(title);
        }
    }
}

static void check_pictures(xmlDoc *doc, const char *const *pngs, size_t png_count)
{
    xmlNode *imgs[16];
    size_t n = 0;
    collect(xmlDocGetRootElement(doc), "img", imgs, &n, 16);
    CHECK(n == png_count);
    for (size_t k = 0; k < n && k < png_count; ++k) {
        xmlChar *src = xmlGetProp(imgs[k], (const xmlChar *)"src");
        const char *prefix = "data:image/png;base64,";
        CHECK(src && strncmp((const char *)src, prefix, strlen(prefix)) == 0);
        size_t got_size = 0, want_size = 0;
        unsigned char *got = src ? b64_decode((const char *)src + strlen(prefix), &got_size) : NULL;
        unsigned char *want = read_all(pngs[k], &want_size);
        CHECK(got && want && got_size == want_size && memcmp(got, want, want_size) == 0);
        free(got);
        free(want);
        xmlFree(src);
    }
}

/// libxml2's HTML parser knows HTML 4: it calls the HTML5 elements the report uses
/// unknown. Any other complaint (a tag not closed, a bad entity, bad UTF-8) counts.
static int html_errors = 0;

static void count_html_error(void *ctx, xmlErrorPtr e)
{
    (void)ctx;
    static const char *const html5[] = {"details", "summary", "figure", "figcaption"};
    if (e->code == XML_HTML_UNKNOWN_TAG && e->str1) {
        for (size_t k = 0; k < sizeof html5 / sizeof html5[0]; ++k) {
            if (strcmp(e->str1, html5[k]) == 0) return;
        }
    }
    ++html_errors;
    fprintf(stderr, "HTML parser: line %d: %s", e->line, e->message ? e->message : "?\n");
}

static void check_html(const char *html, const fixture *fx, const char *const *pngs, size_t png_count)
{
    size_t size = 0;
    char *raw = (char *)read_all(html, &size);
    CHECK(raw != NULL);
    if (!raw) return;
    CHECK(strncmp(raw, "<!DOCTYPE html>", 15) == 0);
    CHECK(strstr(raw, "http://") == NULL && strstr(raw, "https://") == NULL);
    CHECK(strstr(raw, "<script") == NULL && strstr(raw, "<link") == NULL && strstr(raw, "url(") == NULL);
    CHECK(strstr(raw, PROBLEM_NAME) == NULL);
    CHECK_STR_CONTAINS(raw, PROBLEM_NAME_ESCAPED);
    CHECK_STR_CONTAINS(raw, "problems/demo &amp; &lt;test&gt;.yaml");
    CHECK_STR_CONTAINS(raw, "18446744073709551557");
    CHECK_STR_CONTAINS(raw, "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef");
    free(raw);

    html_errors = 0;
    xmlSetStructuredErrorFunc(NULL, count_html_error);
    xmlDoc *doc = htmlReadFile(html, "UTF-8", HTML_PARSE_NONET);
    xmlSetStructuredErrorFunc(NULL, NULL);
    CHECK(doc != NULL);
    CHECK(html_errors == 0);
    if (!doc) return;
    xmlNode *root = xmlDocGetRootElement(doc);
    xmlNode *title = find_element(root, "title", NULL);
    xmlChar *title_text = title ? xmlNodeGetContent(title) : NULL;
    CHECK(title_text && strcmp((const char *)title_text, "Calibration report: " PROBLEM_NAME) == 0);
    xmlFree(title_text);
    CHECK(find_element(root, "b", NULL) == NULL); // the name's <b> stayed text
    check_map(doc, fx, "map-rise-rate", true);
    check_map(doc, fx, "map-max-pressure", false);
    check_pictures(doc, pngs, png_count);

    // Two warning lines in, two list items out, escaped.
    xmlNode *items[8];
    size_t n = 0;
    xmlNode *list = find_element(root, "ul", "warnings-list");
    CHECK(list != NULL);
    if (list) collect(list->children, "li", items, &n, 8);
    CHECK(n == 2);
    if (n == 2) {
        xmlChar *second = xmlNodeGetContent(items[1]);
        CHECK(second && strcmp((const char *)second, "warning: second <i>finding</i>") == 0);
        xmlFree(second);
    }
    // The stage table: a row per stage and level.
    xmlNode *stages = find_element(root, "table", "stages-table");
    xmlNode *rows[32];
    size_t row_count = 0;
    if (stages) collect(stages->children, "tr", rows, &row_count, 32);
    CHECK(row_count == 1 + STAGES * LEVELS);
    xmlFreeDoc(doc);
}

/* ---- the cases --------------------------------------------------------------- */

static void pictures_and_report_should_be_complete(const fixture *fx, const char *dir)
{
    char life[512], pareto[STAGES][512], html[512], msg[2048];
    snprintf(life, sizeof life, "%s/life.png", dir);
    CHECK(dct_tables_plot_life(&fx->t, life, msg, sizeof msg) == DCT_OK);
    if (msg[0] != 'w') fprintf(stderr, "%s\n", msg);
    CHECK(is_png_0644(life));
    const char *pngs[1 + STAGES] = {life};
    const char *captions[1 + STAGES] = {"Maps over life <per torque>"};
    for (size_t s = 0; s < STAGES; ++s) {
        snprintf(pareto[s], sizeof pareto[s], "%s/pareto_%s.png", dir, stage_names[s]);
        const dct_eval *evals[LEVELS];
        size_t counts[LEVELS];
        for (size_t l = 0; l < LEVELS; ++l) {
            evals[l] = fx->evals[s][l];
            counts[l] = EVALS;
        }
        CHECK(dct_tables_plot_pareto(&fx->t, s, evals, counts, pareto[s], msg, sizeof msg) == DCT_OK);
        if (msg[0] != 'w') fprintf(stderr, "%s\n", msg);
        CHECK(is_png_0644(pareto[s]));
        pngs[1 + s] = pareto[s];
        captions[1 + s] = NULL;
    }
    snprintf(html, sizeof html, "%s/report.html", dir);
    const char *warnings = "warning: first\n\n   \nwarning: second <i>finding</i>\n";
    CHECK(dct_tables_write_report(&fx->t, html, pngs, captions, 1 + STAGES, warnings, msg, sizeof msg) == DCT_OK);
    struct stat st;
    CHECK(stat(html, &st) == 0 && (st.st_mode & 07777) == 0644);
    check_html(html, fx, pngs, 1 + STAGES);
    CHECK(entry_count(dir) == 2 + STAGES); // no temporary left beside them
}

static void failures_should_leave_nothing(fixture *fx, const char *dir)
{
    char sub[512], path[600], msg[1024];
    snprintf(sub, sizeof sub, "%s/failures", dir);
    CHECK(mkdir(sub, 0755) == 0);
    // The parent is a file: not writable for anyone, root included.
    snprintf(path, sizeof path, "%s/plain_file", sub);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) fclose(f);
    snprintf(path, sizeof path, "%s/plain_file/report.html", sub);
    CHECK(dct_tables_write_report(&fx->t, path, NULL, NULL, 0, NULL, msg, sizeof msg) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(msg, "report.html");
    snprintf(path, sizeof path, "%s/plain_file/life.png", sub);
    CHECK(dct_tables_plot_life(&fx->t, path, msg, sizeof msg) == DCT_ERR_IO);
    snprintf(path, sizeof path, "%s/missing_dir/report.html", sub);
    CHECK(dct_tables_write_report(&fx->t, path, NULL, NULL, 0, NULL, msg, sizeof msg) == DCT_ERR_IO);
    CHECK(entry_count(sub) == 1);
    if (geteuid() != 0) { // root writes into a read-only folder anyway
        char locked[520];
        snprintf(locked, sizeof locked, "%s/locked", sub);
        CHECK(mkdir(locked, 0555) == 0);
        snprintf(path, sizeof path, "%s/report.html", locked);
        CHECK(dct_tables_write_report(&fx->t, path, NULL, NULL, 0, NULL, msg, sizeof msg) == DCT_ERR_IO);
        snprintf(path, sizeof path, "%s/life.png", locked);
        CHECK(dct_tables_plot_life(&fx->t, path, msg, sizeof msg) == DCT_ERR_IO);
        CHECK(entry_count(locked) == 0);
        CHECK(rmdir(locked) == 0);
    }

    // An existing report stays as it was when a picture is missing or not a PNG.
    char html[600];
    snprintf(html, sizeof html, "%s/report.html", sub);
    CHECK(dct_tables_write_report(&fx->t, html, NULL, NULL, 0, "", msg, sizeof msg) == DCT_OK);
    size_t before_size = 0, after_size = 0;
    unsigned char *before = read_all(html, &before_size);
    snprintf(path, sizeof path, "%s/none.png", sub);
    const char *missing[1] = {path};
    CHECK(dct_tables_write_report(&fx->t, html, missing, NULL, 1, NULL, msg, sizeof msg) == DCT_ERR_IO);
    const char *not_png[1] = {html};
    CHECK(dct_tables_write_report(&fx->t, html, not_png, NULL, 1, NULL, msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(msg, "not a PNG");
    unsigned char *after = read_all(html, &after_size);
    CHECK(before && after && before_size == after_size && memcmp(before, after, before_size) == 0);
    free(before);
    free(after);
    CHECK(entry_count(sub) == 2);

    // A table set that fails its check gives no file at all.
    double saved = fx->life_rows[5].cost;
    fx->life_rows[5].cost = NAN;
    snprintf(path, sizeof path, "%s/bad.html", sub);
    CHECK(dct_tables_write_report(&fx->t, path, NULL, NULL, 0, NULL, msg, sizeof msg) == DCT_ERR_VALUE);
    snprintf(path, sizeof path, "%s/bad.png", sub);
    CHECK(dct_tables_plot_life(&fx->t, path, msg, sizeof msg) == DCT_ERR_VALUE);
    fx->life_rows[5].cost = saved;
    // A picture name gnuplot may not write, and a stage that does not exist.
    snprintf(path, sizeof path, "%s/bad name.png", sub);
    CHECK(dct_tables_plot_life(&fx->t, path, msg, sizeof msg) == DCT_ERR_VALUE);
    size_t zero[LEVELS] = {0};
    const dct_eval *none[LEVELS] = {NULL};
    snprintf(path, sizeof path, "%s/p.png", sub);
    CHECK(dct_tables_plot_pareto(&fx->t, STAGES, none, zero, path, msg, sizeof msg) == DCT_ERR_VALUE);
    CHECK(entry_count(sub) == 2);
}

int main(void)
{
    // The usual umask: every output 0644 (tests/test_plots.c covers 027 and 077).
    umask(022);
    static fixture fx;
    fixture_init(&fx);
    char dir[] = "/tmp/test_tables_report_XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    pictures_and_report_should_be_complete(&fx, dir);
    failures_should_leave_nothing(&fx, dir);
    const char *keep = getenv("DCTCAL_KEEP_TEST_OUTPUT");
    if (keep && keep[0]) {
        printf("output kept in %s\n", dir);
    } else {
        CHECK(dct_remove_tree(dir) == DCT_OK);
    }
    xmlCleanupParser();
    return check_report("test_tables_report");
}
