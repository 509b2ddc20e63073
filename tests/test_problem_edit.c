// SPDX-License-Identifier: MIT
/// Editing a problem file as YAML (include/dctcal/problem_edit.h): an unedited copy of the
/// default problem loads to a model that simulates to the same trace, bit for bit; an edited
/// number reads back to the same double; a key in a missing mapping is created, a removed one is
/// gone; paths that do not exist and files that are not YAML mappings are refused.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/problem_edit.h"
#include "sim_fixture.h"

static const char *const source = "problems/sedan_dct6.yaml";

static dct_problem *load(const char *path)
{
    dct_problem *p = NULL;
    dct_problem_error e;
    if (dct_problem_load(path, &p, &e) != DCT_OK) fprintf(stderr, "load %s: %s\n", path, e.message);
    return p;
}

/// The fast-fidelity trace of a problem file, row-major (rows x cols in *n).
static double *trace_of(const char *path, size_t *n)
{
    dct_run_options opt = dct_run_options_default();
    opt.fidelity = DCT_FIDELITY_FAST;
    opt.record_trace = true;
    fixture f = {0};
    CHECK(fixture_run(&f, path, &opt) == DCT_OK);
    size_t rows = f.result->trace->row_count, cols = f.result->trace->column_count;
    double *v = malloc(rows * cols * sizeof *v);
    for (size_t r = 0; r < rows; ++r) {
        for (size_t c = 0; c < cols; ++c) v[r * cols + c] = dct_trace_at(f.result->trace, r, c);
    }
    *n = rows * cols;
    fixture_free(&f);
    return v;
}

static void test_unedited_copy(const char *dir)
{
    char err[512], out[512];
    snprintf(out, sizeof out, "%s/copy.yaml", dir);
    dct_problem_doc *doc = NULL;
    CHECK(dct_problem_doc_read(source, &doc, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_write(doc, out, "a copy\nof the default problem", err, sizeof err) == DCT_OK);
    dct_problem_doc_free(doc);
    size_t na = 0, nb = 0;
    double *a = trace_of(source, &na), *b = trace_of(out, &nb);
    CHECK(na == nb && na > 0);
    CHECK(na == nb && memcmp(a, b, na * sizeof *a) == 0);
    free(a);
    free(b);
}

static void test_edits(const char *dir)
{
    char err[512], out[512];
    snprintf(out, sizeof out, "%s/edited.yaml", dir);
    dct_problem *nominal = load(source);
    CHECK(nominal != NULL);
    if (!nominal) return;
    dct_problem_doc *doc = NULL;
    CHECK(dct_problem_doc_read(source, &doc, err, sizeof err) == DCT_OK);
    // A value that needs all 17 digits, one that is negative zero, a new mapping, a sequence.
    double inertia = nominal->bodies[1].inertia_kgm2 * (1.0 + 1.0 / 3.0);
    CHECK(dct_problem_doc_set_number(doc, "bodies[1].inertia_kgm2", inertia, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_set_number(doc, "vehicle.road_grade_rad", -0.0, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_set_number(doc, "solver.damping_scale", 1.25, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_set_word(doc, "shift.control", "paper", err, sizeof err) == DCT_OK);
    double life[] = {0, 1e5 / 3.0, 1e5, 2e5, 2.5e5, 2.75e5, 3e5};
    CHECK(dct_problem_doc_set_numbers(doc, "calibration.life_points_km", life, 7, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_has(doc, "engine.intervention"));
    CHECK(dct_problem_doc_remove(doc, "engine.intervention", err, sizeof err) == DCT_OK);
    CHECK(!dct_problem_doc_has(doc, "engine.intervention"));
    CHECK(dct_problem_doc_remove(doc, "engine.intervention", err, sizeof err) == DCT_OK); // absent: fine
    CHECK(dct_problem_doc_write(doc, out, NULL, err, sizeof err) == DCT_OK);
    dct_problem_doc_free(doc);
    dct_problem *p = load(out);
    CHECK(p != NULL);
    if (p) {
        CHECK(p->bodies[1].inertia_kgm2 == inertia);
        CHECK(p->bodies[0].inertia_kgm2 == nominal->bodies[0].inertia_kgm2);
        CHECK(p->solver.damping_scale == 1.25);
        CHECK(p->shift && p->shift->control == DCT_SHIFT_CONTROL_PAPER);
        CHECK(p->engine && !p->engine->intervention.enabled);
        CHECK(p->calibration.life_point_count == 7);
        for (unsigned i = 0; i < 7 && i < p->calibration.life_point_count; ++i) {
            CHECK(p->calibration.life_points_km[i] == life[i]);
        }
    }
    dct_problem_free(p);
    dct_problem_free(nominal);
}

static void test_refusals(const char *dir)
{
    char err[512], bad[512];
    dct_problem_doc *doc = NULL;
    CHECK(dct_problem_doc_read(source, &doc, err, sizeof err) == DCT_OK);
    CHECK(dct_problem_doc_set_number(doc, "bodies[999].inertia_kgm2", 1.0, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "no entry [999]");
    CHECK(dct_problem_doc_set_number(doc, "bodies..x", 1.0, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "malformed");
    CHECK(dct_problem_doc_set_number(doc, "name.x", 1.0, err, sizeof err) == DCT_ERR_VALUE);
    CHECK(dct_problem_doc_set_number(doc, "solver.rtol", NAN, err, sizeof err) == DCT_ERR_VALUE);
    dct_problem_doc_free(doc);
    snprintf(bad, sizeof bad, "%s/list.yaml", dir);
    FILE *fp = fopen(bad, "w");
    fputs("- a\n- b\n", fp);
    fclose(fp);
    CHECK(dct_problem_doc_read(bad, &doc, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "not a mapping");
    fp = fopen(bad, "w");
    fputs("a: [1, 2\n", fp);
    fclose(fp);
    CHECK(dct_problem_doc_read(bad, &doc, err, sizeof err) == DCT_ERR_PARSE);
    CHECK(dct_problem_doc_read("/nonexistent/p.yaml", &doc, err, sizeof err) == DCT_ERR_IO);
}

static void test_number_text(void)
{
    const double v[] = {0.1, 1.0 / 3.0, 2.8e8, 5e-324, 1.7976931348623157e308, -12.5, 100000.0};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; ++i) {
        char t[40];
        dct_number_text(v[i], t, sizeof t);
        CHECK(strtod(t, NULL) == v[i]);
    }
    char t[40];
    dct_number_text(0.1, t, sizeof t);
    CHECK(strcmp(t, "0.1") == 0);
    dct_number_text(-0.0, t, sizeof t);
    CHECK(strcmp(t, "0") == 0);
    // integers below 1e15 as "%.0f" (the calibration's life-point labels and keys: 125000, not 1.25e+05)
    const double whole[] = {125000.0, 1e14, 300000.0, 7.0};
    for (size_t i = 0; i < sizeof whole / sizeof whole[0]; ++i) {
        char f[40];
        snprintf(f, sizeof f, "%.0f", whole[i]);
        dct_number_text(whole[i], t, sizeof t);
        CHECK(strcmp(t, f) == 0);
    }
    dct_number_text(12345.5, t, sizeof t);
    CHECK(strcmp(t, "12345.5") == 0);
}

/// A header naming a file with a carriage return or a Unicode line separator in its name cannot
/// end its comment line: the text after the break is not read as a key (here a second `name`);
/// a Latin-1 byte does not make the file invalid UTF-8.
static void header_should_stay_a_comment(const char *dir)
{
    char err[512], path[600];
    dct_problem_doc *d = NULL;
    CHECK(dct_problem_doc_read("problems/sedan_dct6.yaml", &d, err, sizeof err) == DCT_OK);
    if (!d) return;
    CHECK(dct_problem_doc_remove(d, "calibration.label_map", err, sizeof err) == DCT_OK);
    snprintf(path, sizeof path, "%s/header.yaml", dir);
    CHECK(dct_problem_doc_write(d, path,
                                "from a\rname: injected\nline two \xe2\x80\xa8name: again\x01 \xe9t\xc3\xa9\r\n", err,
                                sizeof err) == DCT_OK);
    dct_problem_doc_free(d);
    dct_problem *p = NULL;
    dct_problem_error pe;
    dct_status st = dct_problem_load(path, &p, &pe);
    if (st != DCT_OK) fprintf(stderr, "header: %s\n", pe.message);
    CHECK(st == DCT_OK);
    if (p) CHECK(strcmp(p->name, "sedan_dct6") == 0);
    dct_problem_free(p);
}

int main(void)
{
    char dir[] = "/tmp/dctcal_edit_XXXXXX";
    if (!mkdtemp(dir)) return 2;
    test_number_text();
    test_unedited_copy(dir);
    test_edits(dir);
    test_refusals(dir);
    header_should_stay_a_comment(dir);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "cannot remove %s\n", dir);
    return check_report("test_problem_edit");
}
