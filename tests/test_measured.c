// SPDX-License-Identifier: MIT
// Measured-shift reader: a generated file round-trips exactly to the printed digits;
// column order, extra columns, optional columns, CRLF, BOM and quoting are handled;
// every file of tests/bad_measured/ fails with the status and message of
// expected.tsv; lines of several megabytes fail cleanly; the sidecar reader is
// strict. Run from the repo root; temporary files go to a mkdtemp folder in /tmp.
#include "dctcal/measured.h"

#include <dirent.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bad_corpus.h"
#include "check.h"

static const char *const bad_dir = "tests/bad_measured";

/* ------------------------------------------------------------------------------ */
/* Temporary files                                                                 */
/* ------------------------------------------------------------------------------ */

static char tmp_dir[] = "/tmp/dctcal_test_measured_XXXXXX";
static bool tmp_ready = false;

/// tmp_dir/name into out.
static const char *tmp_path(char *out, size_t cap, const char *name)
{
    snprintf(out, cap, "%s/%s", tmp_dir, name);
    return out;
}

static int write_file(const char *path, const char *text, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        return -1;
    }
    size_t n = fwrite(text, 1, len, f);
    int rc = fclose(f);
    return n == len && rc == 0 ? 0 : -1;
}

/// Writes text into tmp_dir/name and gives the full path in out.
static const char *write_tmp(char *out, size_t cap, const char *name, const char *text, size_t len)
{
    tmp_path(out, cap, name);
    CHECK(write_file(out, text, len) == 0);
    return out;
}

/// Removes a folder and what it holds (files and folders of files: all the test writes).
static void remove_tree(const char *dir_path)
{
    DIR *d = opendir(dir_path);
    if (d == NULL) {
        return;
    }
    char path[1024];
    for (struct dirent *e = readdir(d); e != NULL; e = readdir(d)) {
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) {
            snprintf(path, sizeof path, "%s/%s", dir_path, e->d_name);
            struct stat sb;
            if (lstat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
                remove_tree(path);
            } else {
                remove(path);
            }
        }
    }
    closedir(d);
    rmdir(dir_path);
}

/* ------------------------------------------------------------------------------ */
/* Generated files                                                                 */
/* ------------------------------------------------------------------------------ */

enum {
    GEN_COLUMNS = 12
};

static const char *const gen_names[GEN_COLUMNS] = {
    "time_s",
    "engine_speed_rpm",
    "drum_speed_rpm",
    "odd_hub_speed_rpm",
    "even_hub_speed_rpm",
    "odd_pressure_cmd_bar",
    "even_pressure_cmd_bar",
    "output_shaft_speed_rpm",
    "vehicle_speed_kmh",
    "odd_pressure_bar",
    "even_pressure_bar",
    "engine_torque_Nm",
};

/// A growing text buffer.
typedef struct text {
    char *s;
    size_t len, cap;
} text;

static void text_add(text *t, const char *s, size_t n)
{
    if (t->len + n + 1 > t->cap) {
        size_t cap = t->cap == 0 ? 4096 : t->cap;
        while (cap < t->len + n + 1) {
            cap *= 2;
        }
        char *b = realloc(t->s, cap);
        CHECK(b != NULL);
        if (b == NULL) {
            exit(2);
        }
        t->s = b;
        t->cap = cap;
    }
    memcpy(t->s + t->len, s, n);
    t->len += n;
    t->s[t->len] = '\0';
}

static void text_str(text *t, const char *s)
{
    text_add(t, s, strlen(s));
}

typedef struct gen_opts {
    size_t n; ///< samples
    double rate_hz;
    double t0_s;     ///< first time stamp
    bool optional;   ///< write the three optional columns
    bool crlf;       ///< CRLF line ends instead of LF
    bool bom;        ///< UTF-8 BOM before the header
    bool reordered;  ///< columns in reverse order, with extra columns between them
    const char *fmt; ///< printf format of every value
} gen_opts;

/// The value of generated column c at sample i: smooth, "high-entropy" numbers.
static double gen_value(size_t c, size_t i, const gen_opts *o)
{
    if (c == 0) {
        return o->t0_s + (double)i / o->rate_hz;
    }
    static const double base[GEN_COLUMNS] = {0,     2513.71, 2511.37, 2497.13, 1471.29, 3.17,
                                             0.213, 612.347, 17.3851, 3.0917,  0.1873,  143.29};
    return base[c] + 0.37 * (double)c * sin(0.0137 * (double)((c + 1) * i)) + 1.0e-3 * (double)i;
}

/// Writes the CSV text of `o` into *t and the value each printed cell reads back as
/// (strtod of the same text) into expect[c * n + i].
static void gen_csv(const gen_opts *o, text *t, double *expect)
{
    const char *eol = o->crlf ? "\r\n" : "\n";
    const size_t ncols = o->optional ? GEN_COLUMNS : GEN_COLUMNS - 3;
    if (o->bom) {
        text_str(t, "\xef\xbb\xbf");
    }
    // Reordered: reverse order, quoted names, and extra columns (one unnamed, as pandas
    // writes its index; one text column with quoted commas and quotes).
    if (o->reordered) {
        text_str(t, "\"\",");
    }
    for (size_t k = 0; k < ncols; ++k) {
        size_t c = o->reordered ? ncols - 1 - k : k;
        if (o->reordered) {
            text_str(t, "\"");
            text_str(t, gen_names[c]);
            text_str(t, "\"");
            if (k == 3) {
                text_str(t, ", gear_label , \"note, with \"\"quotes\"\"\"");
            }
        } else {
            text_str(t, gen_names[c]);
        }
        text_str(t, k + 1 < ncols ? "," : eol);
    }
    char cell[64];
    for (size_t i = 0; i < o->n; ++i) {
        if (o->reordered) {
            snprintf(cell, sizeof cell, "%zu,", i);
            text_str(t, cell);
        }
        for (size_t k = 0; k < ncols; ++k) {
            size_t c = o->reordered ? ncols - 1 - k : k;
            snprintf(cell, sizeof cell, o->fmt, gen_value(c, i, o));
            expect[c * o->n + i] = strtod(cell, NULL);
            text_str(t, cell);
            if (o->reordered && k == 3) {
                text_str(t, i % 2 == 0 ? ", 2nd ,\"x, \"\"y\"\"\"" : ",D,");
            }
            text_str(t, k + 1 < ncols ? "," : eol);
        }
    }
}

static const char *const good_sidecar = "{\n"
                                        "  \"stage\": \"metaphase\",\n"
                                        "  \"rise_rate_bar_per_s\": 23.75,\n"
                                        "  \"max_pressure_bar\": 6.125,\n"
                                        "  \"throttle\": 0.385,\n"
                                        "  \"shift_command_s\": 0.1534\n"
                                        "}\n";

/// Writes tmp_dir/<stem>.csv from `o` and tmp_dir/<stem>.json = sidecar (unless
/// NULL), then loads the CSV. expect must hold GEN_COLUMNS * o->n values.
static dct_status gen_load(const char *stem, const gen_opts *o, const char *sidecar, double *expect, dct_measured **out,
                           char *err, size_t err_size)
{
    text t = {0};
    gen_csv(o, &t, expect);
    char csv[512], json[512], name[256];
    snprintf(name, sizeof name, "%s.csv", stem);
    write_tmp(csv, sizeof csv, name, t.s, t.len);
    free(t.s);
    if (sidecar != NULL) {
        snprintf(name, sizeof name, "%s.json", stem);
        write_tmp(json, sizeof json, name, sidecar, strlen(sidecar));
    }
    return dct_measured_load(csv, out, err, err_size);
}

/// Every column of m equals the expected values exactly (0 tolerance: the reader's
/// strtod of the cell is the same as the test's).
static void check_values(const dct_measured *m, const gen_opts *o, const double *expect)
{
    const size_t ncols = o->optional ? GEN_COLUMNS : GEN_COLUMNS - 3;
    for (size_t c = 0; c < ncols; ++c) {
        const double *a = dct_measured_column(m, gen_names[c]);
        CHECK(a != NULL);
        if (a == NULL) {
            continue;
        }
        size_t bad = 0;
        for (size_t i = 0; i < o->n; ++i) {
            bad += a[i] != expect[c * o->n + i];
        }
        if (bad != 0) {
            fprintf(stderr, "column %s: %zu values differ, e.g. [0] %.17g vs %.17g\n", gen_names[c], bad, a[0],
                    expect[c * o->n]);
        }
        CHECK(bad == 0);
    }
}

/* ------------------------------------------------------------------------------ */
/* Good files                                                                      */
/* ------------------------------------------------------------------------------ */

static void measured_should_round_trip_a_generated_file(void)
{
    const gen_opts o = {.n = 801, .rate_hz = 2000.0, .t0_s = 0.1234, .optional = true, .fmt = "%.9g"};
    double *expect = calloc(GEN_COLUMNS * o.n, sizeof *expect);
    dct_measured *m = NULL;
    char err[1024];
    dct_status st = gen_load("round_trip", &o, good_sidecar, expect, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err);
        free(expect);
        return;
    }
    CHECK(m->sample_count == o.n);
    // 800 steps of 0.5 ms over 0.4 s, each printed to 9 digits: the mean rate is 2 kHz to ~1e-6.
    CHECK_NEAR(m->sample_rate_hz, 2000.0, 2e-3);
    check_values(m, &o, expect);
    // The printed values are the generated ones to the 9 printed digits.
    CHECK_NEAR(m->engine_speed_rpm[400], gen_value(1, 400, &o), 5e-9 * 2600.0);
    CHECK_NEAR(m->time_s[800], 0.5234, 1e-12);
    // The named members are the columns.
    CHECK(m->time_s == dct_measured_column(m, "time_s"));
    CHECK(m->vehicle_speed_kmh == dct_measured_column(m, "vehicle_speed_kmh"));
    CHECK(m->odd_pressure_bar == dct_measured_column(m, "odd_pressure_bar"));
    CHECK(m->engine_torque_nm == dct_measured_column(m, "engine_torque_Nm"));
    CHECK(m->engine_torque_nm == dct_measured_column(m, "engine_torque_nm")); // the simulator's spelling
    CHECK(m->odd_pressure_bar != NULL && m->even_pressure_bar != NULL && m->engine_torque_nm != NULL);
    CHECK(dct_measured_column(m, "no_such_column") == NULL);
    CHECK(dct_measured_column(m, "") == NULL);
    // The sidecar.
    CHECK(strcmp(m->stage, "metaphase") == 0);
    CHECK_NEAR(m->rise_rate_bar_per_s, 23.75, 0.0);
    CHECK_NEAR(m->max_pressure_bar, 6.125, 0.0);
    CHECK_NEAR(m->throttle, 0.385, 0.0);
    CHECK_NEAR(m->shift_command_s, 0.1534, 0.0);
    char path[512];
    CHECK(strcmp(m->source_path, tmp_path(path, sizeof path, "round_trip.csv")) == 0);
    CHECK(strcmp(m->sidecar_path, tmp_path(path, sizeof path, "round_trip.json")) == 0);
    dct_measured_free(m);
    free(expect);
}

static void measured_should_accept_extra_and_reordered_columns(void)
{
    const gen_opts o = {.n = 64, .rate_hz = 1000.0, .t0_s = 0.1, .optional = true, .reordered = true, .fmt = "%.6f"};
    double *expect = calloc(GEN_COLUMNS * o.n, sizeof *expect);
    dct_measured *m = NULL;
    char err[1024];
    dct_status st = gen_load("reordered", &o, good_sidecar, expect, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err);
    } else {
        CHECK(m->sample_count == o.n);
        CHECK_NEAR(m->sample_rate_hz, 1000.0, 1e-9);
        check_values(m, &o, expect);
        CHECK(dct_measured_column(m, "gear_label") == NULL); // ignored, not kept
    }
    dct_measured_free(m);
    free(expect);
}

static void measured_should_leave_absent_optional_columns_null(void)
{
    const gen_opts o = {.n = 20, .rate_hz = 100.0, .t0_s = 0.0, .optional = false, .fmt = "%.4f"};
    double *expect = calloc(GEN_COLUMNS * o.n, sizeof *expect);
    dct_measured *m = NULL;
    char err[1024];
    const char *sidecar = "{\"stage\":\"final\",\"rise_rate_bar_per_s\":40,\"max_pressure_bar\":7,"
                          "\"throttle\":1,\"shift_command_s\":0}";
    dct_status st = gen_load("no_optional", &o, sidecar, expect, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err);
    } else {
        CHECK(m->sample_count == 20); // the fewest accepted
        check_values(m, &o, expect);
        CHECK(m->odd_pressure_bar == NULL && m->even_pressure_bar == NULL && m->engine_torque_nm == NULL);
        CHECK(dct_measured_column(m, "odd_pressure_bar") == NULL);
        CHECK(dct_measured_column(m, "engine_torque_Nm") == NULL);
        CHECK(m->vehicle_speed_kmh != NULL);
        CHECK_NEAR(m->throttle, 1.0, 0.0);
        CHECK_NEAR(m->shift_command_s, 0.0, 0.0); // the first time stamp is inside the span
    }
    dct_measured_free(m);
    free(expect);
}

static void measured_should_read_crlf_and_bom_like_lf(void)
{
    const gen_opts lf = {.n = 100, .rate_hz = 5000.0, .t0_s = 1.5, .optional = true, .fmt = "%.8g"};
    gen_opts crlf = lf, bom = lf, both = lf;
    crlf.crlf = true;
    bom.bom = true;
    both.crlf = true;
    both.bom = true;
    const gen_opts *cases[] = {&crlf, &bom, &both};
    const char *stems[] = {"crlf", "bom", "crlf_bom"};
    double *expect = calloc(GEN_COLUMNS * lf.n, sizeof *expect);
    for (size_t k = 0; k < 3; ++k) {
        dct_measured *m = NULL;
        char err[1024];
        const char *sidecar = "\xef\xbb\xbf{\"stage\":\"early\",\"rise_rate_bar_per_s\":20,\"max_pressure_bar\":6,"
                              "\"throttle\":0.4,\"shift_command_s\":1.5198}\r\n";
        dct_status st = gen_load(stems[k], cases[k], sidecar, expect, &m, err, sizeof err);
        CHECK(st == DCT_OK);
        if (st != DCT_OK) {
            fprintf(stderr, "%s: %s\n", stems[k], err);
        } else {
            CHECK(m->sample_count == lf.n);
            check_values(m, cases[k], expect);
            CHECK(m->engine_torque_nm != NULL); // the last column: no '\r' left on it
        }
        dct_measured_free(m);
    }
    free(expect);
}

/// Header + `rows` data rows at 1 kHz of the 9 required columns, each row given as
/// the cells after the time ("%s" receives the time text).
static void small_csv(text *t, size_t rows, const char *row_fmt, const char *eol)
{
    text_str(t, "time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,"
                "odd_pressure_cmd_bar,even_pressure_cmd_bar,output_shaft_speed_rpm,vehicle_speed_kmh");
    text_str(t, eol);
    char line[512], time_text[32];
    for (size_t i = 0; i < rows; ++i) {
        snprintf(time_text, sizeof time_text, "%.3f", 0.001 * (double)i);
        snprintf(line, sizeof line, row_fmt, time_text);
        text_str(t, line);
        text_str(t, eol);
    }
}

static const char *const plain_sidecar = "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20.5, "
                                         "\"max_pressure_bar\": 6.25, \"throttle\": 0.4, \"shift_command_s\": 0.005}";

/// Writes tmp_dir/<stem>.csv = csv text and the plain sidecar, and loads it.
static dct_status load_csv_text(const char *stem, const char *csv_text, size_t len, dct_measured **m, char *err,
                                size_t err_size)
{
    char csv[512], json[512], name[256];
    snprintf(name, sizeof name, "%s.csv", stem);
    write_tmp(csv, sizeof csv, name, csv_text, len);
    snprintf(name, sizeof name, "%s.json", stem);
    write_tmp(json, sizeof json, name, plain_sidecar, strlen(plain_sidecar));
    return dct_measured_load(csv, m, err, err_size);
}

static void measured_should_accept_the_documented_cell_forms(void)
{
    // Quoted numbers, spaces around cells, "1.", ".5", signs and exponents; no final
    // newline; trailing empty lines.
    text t = {0};
    small_csv(&t, 25, "%s, \"2500.5\" ,2500.,+2499.25,.5e3,-0.0,1E-3,  612.5\t,17.25", "\n");
    text_str(&t, "\n\n");
    dct_measured *m = NULL;
    char err[1024];
    dct_status st = load_csv_text("cell_forms", t.s, t.len, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err);
    } else {
        CHECK(m->sample_count == 25);
        CHECK_NEAR(m->engine_speed_rpm[3], 2500.5, 0.0);
        CHECK_NEAR(m->drum_speed_rpm[3], 2500.0, 0.0);
        CHECK_NEAR(m->odd_hub_speed_rpm[3], 2499.25, 0.0);
        CHECK_NEAR(m->even_hub_speed_rpm[3], 500.0, 0.0);
        CHECK_NEAR(m->odd_pressure_cmd_bar[3], 0.0, 0.0);
        CHECK_NEAR(m->even_pressure_cmd_bar[3], 1e-3, 0.0);
        CHECK_NEAR(m->output_shaft_speed_rpm[3], 612.5, 0.0);
        CHECK_NEAR(m->vehicle_speed_kmh[24], 17.25, 0.0);
        CHECK_NEAR(m->time_s[24], 0.024, 0.0);
    }
    dct_measured_free(m);
    free(t.s);

    // No newline after the last row.
    t = (text){0};
    small_csv(&t, 21, "%s,1,2,3,4,5,6,7,8", "\n");
    t.s[--t.len] = '\0';
    st = load_csv_text("no_final_newline", t.s, t.len, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st == DCT_OK) {
        CHECK(m->sample_count == 21);
        CHECK_NEAR(m->vehicle_speed_kmh[20], 8.0, 0.0);
    }
    dct_measured_free(m);
    free(t.s);
}

/// Writes 40 samples whose step k (between rows k-1 and k) is scaled by `factor`.
static dct_status load_with_odd_step(const char *stem, size_t k, double factor, char *err, size_t err_size)
{
    text t = {0};
    small_csv(&t, 0, "", "\n");
    double time = 0.25;
    char line[256];
    for (size_t i = 0; i < 40; ++i) {
        if (i > 0) {
            time += (i == k ? factor : 1.0) * 1e-3;
        }
        snprintf(line, sizeof line, "%.12g,1,2,3,4,5,6,7,8\n", time);
        text_str(&t, line);
    }
    dct_measured *m = NULL;
    // shift_command_s = 0.005 is outside [0.25, 0.29]: use a sidecar that fits.
    char csv[512], json[512], name[256];
    snprintf(name, sizeof name, "%s.csv", stem);
    write_tmp(csv, sizeof csv, name, t.s, t.len);
    const char *sidecar = "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20.5, \"max_pressure_bar\": 6.25, "
                          "\"throttle\": 0.4, \"shift_command_s\": 0.27}";
    snprintf(name, sizeof name, "%s.json", stem);
    write_tmp(json, sizeof json, name, sidecar, strlen(sidecar));
    free(t.s);
    dct_status st = dct_measured_load(csv, &m, err, err_size);
    dct_measured_free(m);
    return st;
}

static void measured_should_take_steps_within_one_percent_of_the_median(void)
{
    char err[1024];
    CHECK(load_with_odd_step("step_plus_0_9", 17, 1.009, err, sizeof err) == DCT_OK);
    CHECK(load_with_odd_step("step_minus_0_9", 5, 0.991, err, sizeof err) == DCT_OK);
    CHECK(load_with_odd_step("step_plus_1_2", 17, 1.012, err, sizeof err) == DCT_ERR_VALUE);
    // Step 17 is between rows 16 and 17: data row 17 is on line 19.
    CHECK_STR_CONTAINS(err, "step_plus_1_2.csv:19: column 'time_s': step 0.001012 s (from 0.266 s on line 18 to "
                            "0.267012 s) differs from the median step 0.001 s by 1.2 %");
    // A dropped sample: a double step.
    CHECK(load_with_odd_step("dropped_sample", 30, 2.0, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "dropped_sample.csv:32: column 'time_s': step 0.002 s");
}

static void measured_should_accept_the_rate_limits(void)
{
    // 50 Hz and 100 kHz exactly, 20 samples each; then 29 samples with times printed to 9 digits
    // (their binary sum puts the mean rate a rounding below 50 Hz and above 100 kHz: still in).
    const double rates[] = {50.0, 100000.0, 50.0, 100000.0};
    for (size_t k = 0; k < 4; ++k) {
        const gen_opts o = {.n = k < 2 ? 20 : 29, .rate_hz = rates[k], .t0_s = 0.0, .fmt = k < 2 ? "%.12g" : "%.9g"};
        double expect[GEN_COLUMNS * 29];
        dct_measured *m = NULL;
        char err[1024];
        const char *sidecar = "{\"stage\":\"early\",\"rise_rate_bar_per_s\":20,\"max_pressure_bar\":6,"
                              "\"throttle\":0.4,\"shift_command_s\":1e-5}";
        static const char *const names[] = {"rate_50", "rate_100k", "rate_50_9digits", "rate_100k_9digits"};
        dct_status st = gen_load(names[k], &o, sidecar, expect, &m, err, sizeof err);
        CHECK(st == DCT_OK);
        if (st != DCT_OK) {
            fprintf(stderr, "%s\n", err);
        } else {
            CHECK_NEAR(m->sample_rate_hz, rates[k], 1e-9 * rates[k]);
        }
        dct_measured_free(m);
    }
}

static void measured_should_find_the_sidecar_by_replacing_the_extension(void)
{
    text t = {0};
    small_csv(&t, 20, "%s,1,2,3,4,5,6,7,8", "\n");
    char dir[512], csv[512], json[512];
    CHECK(mkdir(tmp_path(dir, sizeof dir, "run.v2"), 0700) == 0);
    // No extension: ".json" is appended; the dot of the folder name is not an extension.
    write_tmp(csv, sizeof csv, "run.v2/shift", t.s, t.len);
    write_tmp(json, sizeof json, "run.v2/shift.json", plain_sidecar, strlen(plain_sidecar));
    dct_measured *m = NULL;
    char err[1024];
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_OK);
    CHECK(m != NULL && strcmp(m->sidecar_path, json) == 0);
    dct_measured_free(m);
    // Any extension is replaced, whatever its case.
    write_tmp(csv, sizeof csv, "run.v2/shift2.CSV", t.s, t.len);
    write_tmp(json, sizeof json, "run.v2/shift2.json", plain_sidecar, strlen(plain_sidecar));
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_OK);
    CHECK(m != NULL && strcmp(m->sidecar_path, json) == 0);
    dct_measured_free(m);
    free(t.s);
}

/* ------------------------------------------------------------------------------ */
/* Bad files                                                                       */
/* ------------------------------------------------------------------------------ */

/// The invariants of every failed load: *out NULL, one line, starts with a path, says
/// what was expected.
static void check_failed_load(const dct_measured *m, const char *err)
{
    CHECK(m == NULL);
    CHECK(strchr(err, '\n') == NULL);
    CHECK(err[0] == '/' || strncmp(err, "tests/", 6) == 0);
    CHECK_STR_CONTAINS(err, "expected");
}

static void measured_case(const char *path, const char *status, const char *substring, void *user)
{
    (void)user;
    static dct_measured not_written;
    dct_measured *m = &not_written; // must be overwritten with NULL
    char err[1024] = "";
    dct_status st = dct_measured_load(path, &m, err, sizeof err);
    if (strcmp(dct_status_name(st), status) != 0 || strstr(err, substring) == NULL) {
        fprintf(stderr, "%s: got %s \"%s\"; expected %s with \"%s\"\n", path, dct_status_name(st), err, status,
                substring);
    }
    CHECK(strcmp(dct_status_name(st), status) == 0);
    CHECK_STR_CONTAINS(err, substring);
    CHECK(strncmp(err, bad_dir, strlen(bad_dir)) == 0);
    check_failed_load(m, err);
    if (m != NULL && m != &not_written) {
        dct_measured_free(m);
    }
}

static void measured_should_reject_every_bad_file(void)
{
    static char tsv[1 << 16];
    if (!corpus_read(bad_dir, tsv, sizeof tsv)) {
        return;
    }
    unsigned cases = corpus_each(bad_dir, tsv, measured_case, NULL);
    CHECK(cases >= 30);

    // Every CSV is listed, and every sidecar belongs to a listed CSV: none is silently left out.
    DIR *dir = opendir(bad_dir);
    CHECK(dir != NULL);
    if (dir == NULL) {
        return;
    }
    for (struct dirent *d = readdir(dir); d != NULL; d = readdir(dir)) {
        char name[512];
        size_t n = strlen(d->d_name);
        if (n > 4 && strcmp(d->d_name + n - 4, ".csv") == 0) {
            snprintf(name, sizeof name, "%s", d->d_name);
        } else if (n > 5 && strcmp(d->d_name + n - 5, ".json") == 0) {
            snprintf(name, sizeof name, "%.*s.csv", (int)(n - 5), d->d_name);
        } else {
            CHECK(strcmp(d->d_name, ".") == 0 || strcmp(d->d_name, "..") == 0 ||
                  strcmp(d->d_name, "expected.tsv") == 0);
            continue;
        }
        if (!corpus_lists(tsv, name)) {
            fprintf(stderr, "%s/%s: %s is not listed in expected.tsv\n", bad_dir, d->d_name, name);
        }
        CHECK(corpus_lists(tsv, name));
    }
    closedir(dir);
}

/// Loads header + body where body is `prefix` + count copies of `unit` + `suffix`.
static void check_huge_line(const char *stem, bool in_header, size_t count, dct_status want, const char *want_sub)
{
    text t = {0};
    const char *header = "time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,"
                         "odd_pressure_cmd_bar,even_pressure_cmd_bar,output_shaft_speed_rpm,vehicle_speed_kmh";
    text_str(&t, header);
    if (in_header) {
        // An ignored extra column with a huge name.
        text_str(&t, ",");
        for (size_t i = 0; i < count; ++i) {
            text_add(&t, "h", 1);
        }
    }
    text_str(&t, "\n");
    for (size_t r = 0; r < 25; ++r) {
        char line[128];
        snprintf(line, sizeof line, "%.3f,1,2,3,4,5,6,7,", 0.001 * (double)r);
        text_str(&t, line);
        if (!in_header && r == 3) {
            for (size_t i = 0; i < count; ++i) {
                text_add(&t, "9", 1);
            }
        } else {
            text_str(&t, "8");
        }
        if (in_header) {
            text_str(&t, ",x");
        }
        text_str(&t, "\n");
    }
    dct_measured *m = NULL;
    char err[1024] = "";
    dct_status st = load_csv_text(stem, t.s, t.len, &m, err, sizeof err);
    free(t.s);
    if (st != want || (want_sub != NULL && strstr(err, want_sub) == NULL)) {
        fprintf(stderr, "%s: got %s \"%s\"\n", stem, dct_status_name(st), err);
    }
    CHECK(st == want);
    if (want != DCT_OK) {
        CHECK_STR_CONTAINS(err, want_sub);
        check_failed_load(m, err);
    }
    dct_measured_free(m);
}

static void measured_should_fail_cleanly_on_lines_of_several_megabytes(void)
{
    const size_t mb5 = (size_t)5 << 20;
    const size_t header_len = strlen("time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,"
                                     "odd_pressure_cmd_bar,even_pressure_cmd_bar,output_shaft_speed_rpm,"
                                     "vehicle_speed_kmh,");
    // A 5 MB header line (a huge ignored column name) and a 5 MB data cell.
    check_huge_line("huge_header", true, mb5, DCT_ERR_PARSE, "huge_header.csv:1: line longer than 1048576 bytes");
    check_huge_line("huge_cell", false, mb5, DCT_ERR_PARSE, "huge_cell.csv:5: line longer than 1048576 bytes");
    // Exactly 1 MiB is still a line; one byte more is not.
    check_huge_line("header_1mib", true, DCT_MEASURED_MAX_LINE_BYTES - header_len, DCT_OK, NULL);
    check_huge_line("header_1mib_plus_1", true, DCT_MEASURED_MAX_LINE_BYTES - header_len + 1, DCT_ERR_PARSE,
                    "header_1mib_plus_1.csv:1: line longer than 1048576 bytes");
    // A 1 MiB number: a valid line, a valid (huge) number of 9s: overflows to Inf.
    check_huge_line("cell_1mib", false, DCT_MEASURED_MAX_LINE_BYTES - strlen("0.003,1,2,3,4,5,6,7,"), DCT_ERR_VALUE,
                    "cell_1mib.csv:5: column 'vehicle_speed_kmh' (cell 9): value '9999");
}

/// One sidecar text that must fail (or load), with the status and message substring.
typedef struct sidecar_case {
    const char *text;
    dct_status status;
    const char *substring;
} sidecar_case;

static void sidecar_should_be_read_strictly(void)
{
    const char *members = "\"rise_rate_bar_per_s\": 20.5, \"max_pressure_bar\": 6.25, \"throttle\": 0.4, "
                          "\"shift_command_s\": 0.005";
    char buf[64][512];
    const char *stages[] = {
        "\"early\"",
        "\"m\\u00e9taphase \\ud83d\\ude97 \\\"q\\\" \\\\ \\/ \\t\"",
        "\"\\ud83d\"",
        "\"\\ude97x\"",
        "\"a\\u0000b\"",
        "\"a\\qb\"",
        "\"a\\u12g4\"",
        "\"\xff\xfe\"",
        "\"\xc0\xaf\"",
        "\"\xed\xa0\x80\"",
        "\"tab\there\"",
        "RAW:{\"stage\": \"unterminated",
        "\"\"",
        "true",
        "null",
        "12",
        "[\"early\"]",
        "nope",
        "\"early\", \"extra_bool\": false, \"extra_null\": null, \"extra_text\": \"x\", \"extra_num\": -1.5e-3",
        "\"early\", \"stage\": \"late\"",
    };
    const sidecar_case expect[] = {
        {NULL, DCT_OK, NULL},
        {NULL, DCT_OK, NULL},
        {NULL, DCT_ERR_PARSE, "column 18: invalid Unicode '\\uD83D'"},
        {NULL, DCT_ERR_PARSE, "column 19: invalid Unicode '\\uDE97'"},
        {NULL, DCT_ERR_PARSE, "column 20: \\u0000 in a string: expected no NUL character"},
        {NULL, DCT_ERR_PARSE, "column 14: invalid escape near '\"a\\q': expected RFC 8259 JSON"},
        {NULL, DCT_ERR_PARSE, "column 17: invalid escape near '\"a\\u12g': expected RFC 8259 JSON"},
        {NULL, DCT_ERR_PARSE, "column 11: unable to decode byte 0xff near '\"': expected UTF-8 text"},
        {NULL, DCT_ERR_PARSE, "unable to decode byte 0xc0"}, // overlong '/'
        {NULL, DCT_ERR_PARSE, "unable to decode byte 0xed"}, // encoded surrogate
        {NULL, DCT_ERR_PARSE, "column 14: control character 0x9 near '\"tab': expected RFC 8259 JSON"},
        {NULL, DCT_ERR_PARSE,
         "column 23: premature end of input near '\"unterminated': expected the rest of the object"},
        {NULL, DCT_ERR_VALUE, "key 'stage': value \"\": expected a non-empty stage name"},
        {NULL, DCT_ERR_VALUE, "key 'stage': value true is a boolean: expected a string"},
        {NULL, DCT_ERR_VALUE, "key 'stage': value null is null: expected a string"},
        {NULL, DCT_ERR_VALUE, "key 'stage': value 12 is a number: expected a string"},
        {NULL, DCT_ERR_PARSE, "key 'stage': nested array: expected a string or a number"},
        {NULL, DCT_ERR_PARSE, "column 14: invalid token near 'nope': expected RFC 8259 JSON"},
        {NULL, DCT_OK, NULL},
        {NULL, DCT_ERR_PARSE, "column 26: duplicate object key near '\"stage\"': expected each key once"},
    };
    const size_t n = sizeof stages / sizeof stages[0];
    CHECK(n == sizeof expect / sizeof expect[0]);
    text t = {0};
    small_csv(&t, 20, "%s,1,2,3,4,5,6,7,8", "\n");
    char csv[512], json[512];
    write_tmp(csv, sizeof csv, "sidecar_case.csv", t.s, t.len);
    free(t.s);
    for (size_t k = 0; k < n; ++k) {
        if (strncmp(stages[k], "RAW:", 4) == 0) {
            snprintf(buf[k], sizeof buf[k], "%s", stages[k] + 4); // the whole file
        } else {
            snprintf(buf[k], sizeof buf[k], "{\"stage\": %s, %s}", stages[k], members);
        }
        write_tmp(json, sizeof json, "sidecar_case.json", buf[k], strlen(buf[k]));
        dct_measured *m = NULL;
        char err[1024] = "";
        dct_status st = dct_measured_load(csv, &m, err, sizeof err);
        if (st != expect[k].status || (expect[k].substring != NULL && strstr(err, expect[k].substring) == NULL)) {
            fprintf(stderr, "sidecar case %zu (%s): got %s \"%s\"\n", k, buf[k], dct_status_name(st), err);
        }
        CHECK(st == expect[k].status);
        if (expect[k].status != DCT_OK) {
            CHECK_STR_CONTAINS(err, expect[k].substring);
            CHECK(strncmp(err, json, strlen(json)) == 0);
            check_failed_load(m, err);
        } else if (k == 1 && m != NULL) {
            CHECK(strcmp(m->stage, "m\xc3\xa9taphase \xf0\x9f\x9a\x97 \"q\" \\ / \t") == 0);
        }
        dct_measured_free(m);
    }

    // Numbers: RFC 8259 only.
    const char *numbers[] = {"20.5", "2.05e1", "2.05E+1",  "205e-1", "-0",    "+20",    ".5",  "5.",
                             "0x14", "1e",     "Infinity", "NaN",    "1e400", "20.5.1", "20 5"};
    const dct_status number_status[] = {DCT_OK,        DCT_OK,        DCT_OK,        DCT_OK,        DCT_ERR_VALUE,
                                        DCT_ERR_PARSE, DCT_ERR_PARSE, DCT_ERR_PARSE, DCT_ERR_PARSE, DCT_ERR_PARSE,
                                        DCT_ERR_PARSE, DCT_ERR_PARSE, DCT_ERR_VALUE, DCT_ERR_PARSE, DCT_ERR_PARSE};
    for (size_t k = 0; k < sizeof numbers / sizeof numbers[0]; ++k) {
        char text_buf[512];
        snprintf(text_buf, sizeof text_buf,
                 "{\"stage\": \"early\", \"rise_rate_bar_per_s\": %s, \"max_pressure_bar\": 6.25, "
                 "\"throttle\": 0.4, \"shift_command_s\": 0.005}",
                 numbers[k]);
        write_tmp(json, sizeof json, "sidecar_case.json", text_buf, strlen(text_buf));
        dct_measured *m = NULL;
        char err[1024] = "";
        dct_status st = dct_measured_load(csv, &m, err, sizeof err);
        if (st != number_status[k]) {
            fprintf(stderr, "number %s: got %s \"%s\"\n", numbers[k], dct_status_name(st), err);
        }
        CHECK(st == number_status[k]);
        if (st == DCT_OK) {
            CHECK_NEAR(m->rise_rate_bar_per_s, 20.5, 0.0);
        } else {
            check_failed_load(m, err);
            // A value jansson reads is named by its key; a syntax error by jansson's line and column.
            CHECK(strstr(err, "key 'rise_rate_bar_per_s'") != NULL ||
                  strstr(err, "sidecar_case.json:1: column ") != NULL);
        }
        dct_measured_free(m);
    }

    // Structure: empty object, whitespace only, more members than the cap.
    write_tmp(json, sizeof json, "sidecar_case.json", "{ }", 3);
    dct_measured *m = NULL;
    char err[1024] = "";
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_VALUE);
    // The stage is optional (dctcal identify finds it): the first key missing is the rise rate.
    CHECK_STR_CONTAINS(err, "key 'rise_rate_bar_per_s' is missing: expected a number");
    write_tmp(json, sizeof json, "sidecar_case.json", " \n\t\r\n ", 6);
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "empty file: expected a JSON object");
    text many = {0};
    text_str(&many, "{");
    for (int k = 0; k < 300; ++k) {
        char member[32];
        snprintf(member, sizeof member, "\"k%d\": %d, ", k, k);
        text_str(&many, member);
    }
    text_str(&many, plain_sidecar + 1);
    write_tmp(json, sizeof json, "sidecar_case.json", many.s, many.len);
    free(many.s);
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "more than 256 members: expected a small flat object");
    // A sidecar larger than 64 KiB.
    text big = {0};
    text_str(&big, "{\"note\": \"");
    for (int k = 0; k < 70000; ++k) {
        text_add(&big, "n", 1);
    }
    text_str(&big, "\", ");
    text_str(&big, plain_sidecar + 1);
    write_tmp(json, sizeof json, "sidecar_case.json", big.s, big.len);
    free(big.s);
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "file is larger than 65536 bytes: expected a small JSON sidecar");
    CHECK(m == NULL);
}

static void measured_should_check_the_sidecar_against_the_recording(void)
{
    text t = {0};
    small_csv(&t, 30, "%s,1,2,3,4,5,6,7,8", "\n"); // 0 .. 0.029 s
    char csv[512], json[512];
    write_tmp(csv, sizeof csv, "span.csv", t.s, t.len);
    free(t.s);
    const char *times[] = {"0", "0.029", "-0.0001", "0.0291"};
    const dct_status want[] = {DCT_OK, DCT_OK, DCT_ERR_VALUE, DCT_ERR_VALUE};
    for (size_t k = 0; k < 4; ++k) {
        char text_buf[512];
        snprintf(text_buf, sizeof text_buf,
                 "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20.5, \"max_pressure_bar\": 6.25, "
                 "\"throttle\": 0.4, \"shift_command_s\": %s}",
                 times[k]);
        write_tmp(json, sizeof json, "span.json", text_buf, strlen(text_buf));
        dct_measured *m = NULL;
        char err[1024] = "";
        CHECK(dct_measured_load(csv, &m, err, sizeof err) == want[k]);
        if (want[k] != DCT_OK) {
            CHECK_STR_CONTAINS(err, "key 'shift_command_s'");
            CHECK_STR_CONTAINS(err, "expected a time inside the recorded span [0, 0.029] s of");
            check_failed_load(m, err);
        }
        dct_measured_free(m);
    }
    // A rise rate of 0 is rejected like a negative one, a max pressure of 0 too.
    const char *bad[] = {
        "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 0, \"max_pressure_bar\": 6.25, \"throttle\": 0.4, "
        "\"shift_command_s\": 0.005}",
        "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20, \"max_pressure_bar\": 0, \"throttle\": 0.4, "
        "\"shift_command_s\": 0.005}",
        "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20, \"max_pressure_bar\": 6, \"throttle\": -0.1, "
        "\"shift_command_s\": 0.005}",
    };
    const char *sub[] = {"key 'rise_rate_bar_per_s': value 0: expected > 0",
                         "key 'max_pressure_bar': value 0: expected > 0",
                         "key 'throttle': value -0.1: expected a value in [0, 1]"};
    for (size_t k = 0; k < 3; ++k) {
        write_tmp(json, sizeof json, "span.json", bad[k], strlen(bad[k]));
        dct_measured *m = NULL;
        char err[1024] = "";
        CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_VALUE);
        CHECK_STR_CONTAINS(err, sub[k]);
        check_failed_load(m, err);
    }
}

static void measured_should_reject_more_column_mistakes(void)
{
    // Both spellings of the torque column: one column given twice.
    text t = {0};
    text_str(&t, "time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,odd_pressure_cmd_bar,"
                 "even_pressure_cmd_bar,output_shaft_speed_rpm,vehicle_speed_kmh,engine_torque_Nm,engine_torque_nm\n");
    for (int i = 0; i < 20; ++i) {
        char line[128];
        snprintf(line, sizeof line, "%.3f,1,2,3,4,5,6,7,8,9,10\n", 0.001 * i);
        text_str(&t, line);
    }
    dct_measured *m = NULL;
    char err[1024] = "";
    CHECK(load_csv_text("torque_twice", t.s, t.len, &m, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "torque_twice.csv:1: column 'engine_torque_Nm' appears twice (cells 10 and 11)");
    check_failed_load(m, err);
    free(t.s);
    // Several missing columns are all named.
    const char *few = "time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,"
                      "odd_pressure_cmd_bar,even_pressure_cmd_bar\n0,1,2,3,4,5,6\n";
    CHECK(load_csv_text("two_missing", few, strlen(few), &m, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "two_missing.csv:1: missing columns 'output_shaft_speed_rpm', 'vehicle_speed_kmh': "
                            "expected a header with");
    // An empty header line; a header with a lone CR line end.
    CHECK(load_csv_text("empty_header", "\n0,1\n", 5, &m, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "empty_header.csv:1: empty header line: expected the column names");
    CHECK(load_csv_text("cr_only", "time_s\r1\r", 9, &m, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "cr_only.csv:1: carriage return at byte 7 inside the line: expected LF or CRLF");
    // A cell quoted with text after the closing quote; a quoted empty cell.
    t = (text){0};
    small_csv(&t, 20, "%s,\"1\"x,2,3,4,5,6,7,8", "\n");
    CHECK(load_csv_text("after_quote", t.s, t.len, &m, err, sizeof err) == DCT_ERR_PARSE);
    CHECK_STR_CONTAINS(err, "after_quote.csv:2: column 'engine_speed_rpm' (cell 2): text after the closing quote: "
                            "expected ',' or the end of the line");
    free(t.s);
    t = (text){0};
    small_csv(&t, 20, "%s,1,\"\",3,4,5,6,7,8", "\n");
    CHECK(load_csv_text("quoted_empty", t.s, t.len, &m, err, sizeof err) == DCT_ERR_VALUE);
    CHECK_STR_CONTAINS(err, "quoted_empty.csv:2: column 'drum_speed_rpm' (cell 3): empty cell: expected a number");
    free(t.s);
    // A NUL byte inside a number.
    t = (text){0};
    small_csv(&t, 20, "%s,1,2,3,4,5,6,7,8", "\n");
    char *eight = strstr(t.s, ",8\n0.003");
    CHECK(eight != NULL);
    if (eight != NULL) {
        eight[1] = '\0';
        CHECK(load_csv_text("nul_byte", t.s, t.len, &m, err, sizeof err) == DCT_ERR_PARSE);
        CHECK_STR_CONTAINS(err,
                           "nul_byte.csv:4: column 'vehicle_speed_kmh' (cell 9): value '\\x00': expected a decimal");
    }
    free(t.s);
    CHECK(m == NULL);
}

static void measured_should_report_io_errors(void)
{
    dct_measured *m = NULL;
    char err[1024] = "";
    const char *path = "tests/bad_measured/no_such_file.csv";
    CHECK(dct_measured_load(path, &m, err, sizeof err) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(err, "tests/bad_measured/no_such_file.csv: cannot open: ");
    check_failed_load(m, err);
    // A folder opens on Linux but cannot be read.
    char dir[512], json[512];
    CHECK(mkdir(tmp_path(dir, sizeof dir, "folder.csv"), 0700) == 0);
    write_tmp(json, sizeof json, "folder.json", plain_sidecar, strlen(plain_sidecar));
    CHECK(dct_measured_load(dir, &m, err, sizeof err) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(err, "folder.csv: read error: ");
    check_failed_load(m, err);
    // A folder as the sidecar.
    char csv[512];
    text t = {0};
    small_csv(&t, 20, "%s,1,2,3,4,5,6,7,8", "\n");
    write_tmp(csv, sizeof csv, "sidecar_folder.csv", t.s, t.len);
    free(t.s);
    CHECK(mkdir(tmp_path(dir, sizeof dir, "sidecar_folder.json"), 0700) == 0);
    CHECK(dct_measured_load(csv, &m, err, sizeof err) == DCT_ERR_IO);
    CHECK_STR_CONTAINS(err, "sidecar_folder.json: read error: ");
    check_failed_load(m, err);
}

static void measured_api_should_accept_null_where_documented(void)
{
    dct_measured_free(NULL);
    CHECK(dct_measured_column(NULL, "time_s") == NULL);
    dct_measured *m = NULL;
    // err may be NULL or tiny: the status alone still says what happened.
    CHECK(dct_measured_load("tests/bad_measured/nan_cell.csv", &m, NULL, 0) == DCT_ERR_VALUE);
    CHECK(m == NULL);
    char tiny[8] = "xxxxxxx";
    CHECK(dct_measured_load("tests/bad_measured/nan_cell.csv", &m, tiny, sizeof tiny) == DCT_ERR_VALUE);
    CHECK(strlen(tiny) == 7 && strncmp(tiny, "tests/b", 7) == 0);
    char one[1] = {'x'};
    CHECK(dct_measured_load("tests/bad_measured/nan_cell.csv", &m, one, 1) == DCT_ERR_VALUE);
    CHECK(one[0] == '\0');
    text t = {0};
    small_csv(&t, 20, "%s,1,2,3,4,5,6,7,8", "\n");
    char csv[512];
    char json[512];
    write_tmp(csv, sizeof csv, "null_err.csv", t.s, t.len);
    write_tmp(json, sizeof json, "null_err.json", plain_sidecar, strlen(plain_sidecar));
    free(t.s);
    CHECK(dct_measured_load(csv, &m, NULL, 0) == DCT_OK);
    CHECK(m != NULL && dct_measured_column(m, NULL) == NULL);
    dct_measured_free(m);
}

/// The text between "```<lang>\n" and the next "\n```" of doc, NUL-terminated in place
/// (with its last newline kept), or NULL.
static char *doc_block(char *doc, const char *lang)
{
    char fence[32];
    snprintf(fence, sizeof fence, "```%s\n", lang);
    char *start = strstr(doc, fence);
    char *end = start != NULL ? strstr(start + strlen(fence), "\n```") : NULL;
    if (start == NULL || end == NULL) {
        return NULL;
    }
    end[1] = '\0';
    return start + strlen(fence);
}

/// The example of docs/measured-format.md loads, so the documentation cannot drift.
static void measured_format_doc_example_should_load(void)
{
    FILE *f = fopen("docs/measured-format.md", "rb");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    static char doc[1 << 17];
    size_t n = fread(doc, 1, sizeof doc - 1, f);
    fclose(f);
    doc[n] = '\0';
    static char copy[sizeof doc];
    memcpy(copy, doc, n + 1);
    char *csv_text = doc_block(doc, "csv");
    char *json_text = doc_block(copy, "json");
    CHECK(csv_text != NULL && json_text != NULL);
    if (csv_text == NULL || json_text == NULL) {
        return;
    }
    char csv[512], json[512];
    write_tmp(csv, sizeof csv, "shift1.csv", csv_text, strlen(csv_text));
    write_tmp(json, sizeof json, "shift1.json", json_text, strlen(json_text));
    dct_measured *m = NULL;
    char err[1024] = "";
    dct_status st = dct_measured_load(csv, &m, err, sizeof err);
    CHECK(st == DCT_OK);
    if (st != DCT_OK) {
        fprintf(stderr, "%s\n", err);
        return;
    }
    CHECK(m->sample_count == 20);
    CHECK_NEAR(m->sample_rate_hz, 100.0, 1e-9);
    CHECK(m->odd_pressure_bar == NULL && m->even_pressure_bar != NULL && m->engine_torque_nm != NULL);
    CHECK_NEAR(m->engine_torque_nm[9], 152.4, 0.0);
    CHECK_NEAR(m->engine_torque_nm[10], 148.9, 0.0);
    CHECK(strcmp(m->stage, "metaphase") == 0);
    CHECK_NEAR(m->shift_command_s, 0.55, 0.0);
    dct_measured_free(m);
}

int main(void)
{
    tmp_ready = mkdtemp(tmp_dir) != NULL;
    CHECK(tmp_ready);
    if (!tmp_ready) {
        return check_report("test_measured");
    }
    measured_should_round_trip_a_generated_file();
    measured_should_accept_extra_and_reordered_columns();
    measured_should_leave_absent_optional_columns_null();
    measured_should_read_crlf_and_bom_like_lf();
    measured_should_accept_the_documented_cell_forms();
    measured_should_take_steps_within_one_percent_of_the_median();
    measured_should_accept_the_rate_limits();
    measured_should_find_the_sidecar_by_replacing_the_extension();
    measured_should_reject_every_bad_file();
    measured_should_fail_cleanly_on_lines_of_several_megabytes();
    sidecar_should_be_read_strictly();
    measured_should_check_the_sidecar_against_the_recording();
    measured_should_reject_more_column_mistakes();
    measured_should_report_io_errors();
    measured_api_should_accept_null_where_documented();
    measured_format_doc_example_should_load();
    remove_tree(tmp_dir);
    return check_report("test_measured");
}
