// SPDX-License-Identifier: MIT
// libFuzzer target for the measured-shift reader (measured.h).
//
// Default build: the input is the CSV; a fixed valid sidecar lies beside it.
// Built with -DDCT_FUZZ_SIDECAR (run.sh makes it fuzz_sidecar): the input is the
// sidecar JSON; a fixed valid CSV lies beside it.
//
// Both files live in one per-process temporary folder; the fuzzed one is rewritten
// each iteration. Checked on every input: success exactly when *out is set; a
// success obeys every documented guarantee (sample count, strictly increasing and
// uniform time, rate range, finite values, sidecar ranges); a failure leaves a
// one-line message that starts with one of the two paths and says what was expected.
// Anything else aborts (a finding). Built and run by tests/fuzz/run.sh.
#include "dctcal/measured.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char fuzz_dir[4096];
static char csv_path[4096 + 32];
static char json_path[4096 + 32];

// For CSV inputs whose times start at 0.1 s (the seed corpus: 0.1 .. 0.123 s at 1 kHz)
// the shift command 0.105 s lies inside the span.
static const char fixed_sidecar[] = "{\"stage\": \"early\", \"rise_rate_bar_per_s\": 20.5, \"max_pressure_bar\": "
                                    "6.25, \"throttle\": 0.4, \"shift_command_s\": 0.105}\n";

static void write_or_die(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        perror("fuzz_measured: writing a file");
        abort();
    }
}

static void fuzz_cleanup(void)
{
    remove(csv_path);
    remove(json_path);
    rmdir(fuzz_dir);
}

/// A private folder under $TMPDIR (run.sh points it into its work folder) or /tmp,
/// with the fixed file of this build in it.
static void fuzz_init(void)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(fuzz_dir, sizeof fuzz_dir, "%s/dctcal_fuzz_measured_XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(fuzz_dir) == NULL) {
        perror("fuzz_measured: mkdtemp");
        abort();
    }
    snprintf(csv_path, sizeof csv_path, "%s/input.csv", fuzz_dir);
    snprintf(json_path, sizeof json_path, "%s/input.json", fuzz_dir);
    atexit(fuzz_cleanup);
#ifdef DCT_FUZZ_SIDECAR
    // Times 0 .. 0.023 s at 1 kHz, so the 0.005 s of the tests/bad_measured sidecars fits.
    char csv[8192];
    size_t n = (size_t)snprintf(csv, sizeof csv,
                                "time_s,engine_speed_rpm,drum_speed_rpm,odd_hub_speed_rpm,even_hub_speed_rpm,"
                                "odd_pressure_cmd_bar,even_pressure_cmd_bar,output_shaft_speed_rpm,"
                                "vehicle_speed_kmh\n");
    for (int i = 0; i < 24; ++i) {
        n += (size_t)snprintf(csv + n, sizeof csv - n, "%.3f,2513.7,2513.7,2497.1,1471.3,0.3,%.4f,612.3,17.39\n",
                              0.001 * i, 0.0205 * i);
    }
    write_or_die(csv_path, csv, n);
#else
    write_or_die(json_path, fixed_sidecar, sizeof fixed_sidecar - 1);
#endif
}

static void fail_check(const char *what)
{
    fprintf(stderr, "fuzz_measured: broken guarantee: %s\n", what);
    abort();
}

/// The guarantees of measured.h for a successful load.
static void check_success(const dct_measured *m)
{
    if (m->sample_count < DCT_MEASURED_MIN_SAMPLES) {
        fail_check("sample_count");
    }
    if (!(m->sample_rate_hz >= DCT_MEASURED_MIN_RATE_HZ && m->sample_rate_hz <= DCT_MEASURED_MAX_RATE_HZ)) {
        fail_check("sample_rate_hz");
    }
    const char *names[] = {"time_s",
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
                           "engine_torque_Nm"};
    for (size_t c = 0; c < sizeof names / sizeof names[0]; ++c) {
        const double *a = dct_measured_column(m, names[c]);
        if (a == NULL) {
            if (c < 9) {
                fail_check("a required column is NULL");
            }
            continue;
        }
        for (size_t i = 0; i < m->sample_count; ++i) {
            if (!isfinite(a[i])) {
                fail_check("a non-finite value");
            }
        }
    }
    const double *t = m->time_s;
    const size_t n = m->sample_count;
    double step_min = INFINITY, step_max = 0.0;
    for (size_t i = 1; i < n; ++i) {
        double step = t[i] - t[i - 1];
        if (!(step > 0.0)) {
            fail_check("time not strictly increasing");
        }
        step_min = fmin(step_min, step);
        step_max = fmax(step_max, step);
    }
    // Every step is within 1 % of the median, so max/min <= 1.01/0.99.
    const double tol = DCT_MEASURED_RATE_TOLERANCE;
    if (step_max > step_min * (1.0 + tol) / (1.0 - tol) * (1.0 + 1e-12)) {
        fail_check("steps not uniform");
    }
    // The stage is optional (NULL when absent) but never empty when given.
    if ((m->stage != NULL && m->stage[0] == '\0') || !(m->rise_rate_bar_per_s > 0.0) || !(m->max_pressure_bar > 0.0) ||
        !(m->throttle >= 0.0 && m->throttle <= 1.0) ||
        !(m->shift_command_s >= t[0] && m->shift_command_s <= t[n - 1])) {
        fail_check("sidecar fields");
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static int ready = 0;
    if (!ready) {
        fuzz_init();
        ready = 1;
    }
#ifdef DCT_FUZZ_SIDECAR
    write_or_die(json_path, data, size);
#else
    write_or_die(csv_path, data, size);
#endif
    dct_measured *m = NULL;
    char err[1024] = "";
    dct_status st = dct_measured_load(csv_path, &m, err, sizeof err);
    if ((st == DCT_OK) != (m != NULL)) {
        fprintf(stderr, "fuzz_measured: status %s but *out %s\n", dct_status_name(st), m != NULL ? "set" : "NULL");
        abort();
    }
    if (st == DCT_OK) {
        check_success(m);
    } else if (st != DCT_ERR_NOMEM &&
               (strchr(err, '\n') != NULL || strstr(err, "expected") == NULL ||
                (strncmp(err, csv_path, strlen(csv_path)) != 0 && strncmp(err, json_path, strlen(json_path)) != 0))) {
        fprintf(stderr, "fuzz_measured: %s with a malformed message: \"%s\"\n", dct_status_name(st), err);
        abort();
    }
    dct_measured_free(m);
    return 0;
}
