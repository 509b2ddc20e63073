// SPDX-License-Identifier: MIT
// The diagnosis's phase events (docs/diagnose.md "Where"): the on-coming clutch is
// synchronised where the simulator says so (docs/metrics.md), a stay of |drum - even hub|
// inside the band for the dwell, not where a judder peak first touches the drum speed.
// Constructed slips with known answers, then exact-model recordings whose shift-time error
// must stay within what the recorder's noise allows.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/synth.h"
#include "diagnose/diag_impl.h"
#include "report_text.h"

enum {
    FS = 1000,
    N = 1500
};

static double t_buf[N], v_buf[DCT_DIAG_CHANNELS][N];

/// A 1st -> 2nd upshift's speeds at 1 kHz: the drum at 3000 rpm, the odd hub locked to it until
/// 0.35 s and then falling away, the even hub given by `slip(t)` (drum - even hub).
static channels upshift(double (*slip)(double t), double noise_rpm, unsigned seed)
{
    srand(seed);
    channels c = {0};
    c.n = N;
    c.t = t_buf;
    c.t_command = 0.30;
    for (size_t i = 0; i < N; ++i) {
        double t = (double)i / FS;
        // Box-Muller pairs of Gaussian noise, one per channel.
        double g[4];
        for (int k = 0; k < 4; k += 2) {
            double u1 = (rand() + 1.0) / (RAND_MAX + 2.0), u2 = (rand() + 1.0) / (RAND_MAX + 2.0);
            g[k] = sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
            g[k + 1] = sqrt(-2.0 * log(u1)) * sin(2.0 * M_PI * u2);
        }
        t_buf[i] = t;
        v_buf[0][i] = 3000.0 + noise_rpm * g[0];
        v_buf[1][i] = 3000.0 + noise_rpm * g[1];
        v_buf[2][i] = (t < 0.35 ? 3000.0 : 3000.0 + 2000.0 * (t - 0.35)) + noise_rpm * g[2];
        v_buf[3][i] = 3000.0 - slip(t) + noise_rpm * g[3];
        v_buf[4][i] = 700.0;
        v_buf[5][i] = 20.0;
    }
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) c.v[k] = v_buf[k];
    return c;
}

/// Slip falls from 900 to 300 rpm, judders from 0.8 s with minima touching zero slip every
/// 0.1 s (each within 50 rpm for 27 ms, less than the dwell), then falls to zero by 1.15 s.
static double judder(double t)
{
    if (t < 0.5) return 900.0;
    if (t < 0.8) return 900.0 - 2000.0 * (t - 0.5);
    if (t < 1.1) return 150.0 * (1.0 + cos(2.0 * M_PI * 10.0 * (t - 0.8)));
    return fmax(0.0, 300.0 - 6000.0 * (t - 1.1));
}

/// Slip falls linearly and reaches zero at 0.9 s, locked after it.
static double ramp(double t)
{
    return t < 0.5 ? 900.0 : fmax(0.0, 900.0 * (0.9 - t) / 0.4);
}

/// Reaches the band 0.1 s before the record ends and stays in it.
static double late(double t)
{
    return fmax(0.0, 900.0 - 900.0 * (t - 0.5) / 0.89);
}

/// Never reaches the band.
static double never(double t)
{
    return t < 0.5 ? 900.0 : 300.0;
}

/// The time at which slip(t) first stays within band_rpm (noise-free): found on a fine grid.
static double first_stay(double (*slip)(double t), double band_rpm)
{
    double last_out = 0.0;
    for (double t = 0.36; t < 1.5; t += 1e-4)
        if (fabs(slip(t)) > band_rpm) last_out = t;
    return last_out;
}

static void constructed_slips(void)
{
    double s[DCT_DIAG_PHASES + 1];
    // The judder's peaks touch zero slip from 0.8 s on; synchronised only at the final stay.
    channels c = upshift(judder, 3.0, 1);
    diag_phase_events(&c, 50.0, 0.2, s);
    double truth = first_stay(judder, 50.0);
    printf("judder: sync %.3f s, truth %.3f s\n", s[3], truth);
    CHECK(s[3] > 1.1);
    // The 30 Hz low-pass delays the crossing by its group delay at the slip's frequencies (a few
    // ms); noise of 3 rpm on each channel moves it by a few ms more at this slope.
    CHECK(fabs(s[3] - truth) < 0.015);
    CHECK_NEAR(s[1], 0.30, 1e-12);
    // The off-going hub leaves the drum at 2000 rpm/s from 0.35 s: 40 rpm after 20 ms, plus the filter.
    CHECK(s[2] > 0.36 && s[2] < 0.38);

    c = upshift(ramp, 3.0, 2);
    diag_phase_events(&c, 50.0, 0.2, s);
    truth = first_stay(ramp, 50.0);
    printf("ramp: sync %.3f s, truth %.3f s\n", s[3], truth);
    CHECK(fabs(s[3] - truth) < 0.015);

    // A stay that reaches the end of the record shorter than the dwell still counts.
    c = upshift(late, 3.0, 3);
    diag_phase_events(&c, 50.0, 0.2, s);
    truth = first_stay(late, 50.0);
    printf("late: sync %.3f s, truth %.3f s\n", s[3], truth);
    CHECK(truth > 1.3);
    CHECK(fabs(s[3] - truth) < 0.015);

    // No stay at all: the inertia phase lasts to the end of the record.
    c = upshift(never, 3.0, 4);
    diag_phase_events(&c, 50.0, 0.2, s);
    CHECK_NEAR(s[3], c.t[c.n - 1], 1e-12);
    CHECK_NEAR(s[4], c.t[c.n - 1], 1e-12);
}

/// A record that starts half a sample before the command, at 50 Hz (the 30 Hz low-pass is then
/// at 10 Hz), with a 100 rpm spike in the odd hub's first sample: the off-going clutch slips when
/// its hub leaves the drum (0.07 s into the record, 40 rpm 20 ms later, plus the filter's delay),
/// not at the first sample after the command, where the filtered spike alone still reads 49 rpm.
static void first_sample_spike(void)
{
    enum {
        M = 60
    };
    static double t[M], v[DCT_DIAG_CHANNELS][M];
    channels c = {0};
    c.n = M;
    c.t = t;
    c.t_command = 0.01;
    for (size_t i = 0; i < M; ++i) {
        t[i] = 0.02 * (double)i;
        double tt = t[i] + 0.28; // on ramp()'s clock: the odd hub departs at 0.35 s
        v[0][i] = v[1][i] = 3000.0;
        v[2][i] = tt < 0.35 ? 3000.0 : 3000.0 + 2000.0 * (tt - 0.35);
        v[3][i] = 3000.0 - ramp(tt);
        v[4][i] = 700.0;
        v[5][i] = 20.0;
    }
    v[2][0] += 100.0;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) c.v[k] = v[k];
    double s[DCT_DIAG_PHASES + 1];
    diag_phase_events(&c, 50.0, 0.2, s);
    printf("spike: the off-going slips at %.3f s of the record\n", s[2]);
    CHECK(s[2] >= 0.09 && s[2] <= 0.15);
}

/// Records of 2 and 3 samples: events inside the record, nothing read outside it (run under
/// AddressSanitizer in CI).
static void tiny_records(void)
{
    for (size_t m = 2; m <= 3; ++m) {
        double t[3] = {0.0, 0.01, 0.02}, v[DCT_DIAG_CHANNELS][3];
        channels c = {0};
        c.n = m;
        c.t = t;
        c.t_command = 0.005;
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
            for (size_t i = 0; i < 3; ++i) v[k][i] = k == 3 ? 2000.0 : 3000.0;
            c.v[k] = v[k];
        }
        double s[DCT_DIAG_PHASES + 1];
        diag_phase_events(&c, 50.0, 0.2, s);
        for (int p = 0; p <= DCT_DIAG_PHASES; ++p) CHECK(s[p] >= t[0] && s[p] <= t[m - 1]);
        CHECK_NEAR(s[3], t[m - 1], 1e-12); // never within 50 rpm: the inertia phase lasts to the end
    }
}

/// An exact-model recording (the default problem's own plant at fast fidelity, recorded at
/// 1 kHz with 3 rpm noise, as the independent plant's data are) replayed through that model:
/// the shift ends in micro-slip (about 25 rpm), so the slip crosses the 50 rpm band edge slowly,
/// at about 400 rpm/s, and a replay a few rpm off there (the engine torque is replayed from its
/// 10 ms bus signal) moves the crossing by tens of ms: 25-35 ms without noise here. 50 ms is
/// 20 rpm of slip at that slope, 40 % of the band; the old rule (the first sample within
/// 25 rpm, 20 ms after the off-going slips) reported 415-441 ms on these shifts.
static void exact_model_shift_time(void)
{
    char dir[] = "/tmp/dctcal_test_phase_XXXXXX";
    if (!mkdtemp(dir)) {
        CHECK(!"mkdtemp");
        return;
    }
    const char *problem_path = "problems/sedan_dct6.yaml";
    dct_problem *problem = NULL;
    dct_problem_error pe;
    char err[1024];
    CHECK(dct_problem_load(problem_path, &problem, &pe) == DCT_OK);
    dct_model *model = problem ? dct_model_create(problem, err, sizeof err) : NULL;
    CHECK(model != NULL);
    const char *stages[] = {"early", "final"};
    for (int k = 0; model && k < 2; ++k) {
        dct_synth_def sd = dct_synth_def_default();
        sd.stage = stages[k];
        sd.fidelity = DCT_FIDELITY_FAST;
        sd.noise_rpm = 3.0;
        sd.sample_hz = 1000.0;
        sd.seed = (uint64_t)(k + 7);
        char prefix[128], csv[160];
        snprintf(prefix, sizeof prefix, "%s/%s", dir, stages[k]);
        snprintf(csv, sizeof csv, "%s.csv", prefix);
        CHECK(dct_synth_write(problem_path, &sd, prefix, err, sizeof err) == DCT_OK);
        dct_measured *m = NULL, *w = NULL;
        dct_diag_def def = dct_diag_def_default();
        def.problem = problem;
        dct_diag_stats st;
        double t0, t1;
        if (dct_measured_load(csv, &m, err, sizeof err) == DCT_OK) {
            dct_diag_window(model, m, &t0, &t1);
            if (dct_measured_window(m, t0, t1, &w) == DCT_OK &&
                dct_diag_shift_stats(model, w, NULL, &def, &st, err, sizeof err) == DCT_OK) {
                printf("%s: shift-time error %.1f ms\n", stages[k], 1e3 * st.shift_time_error_s);
                CHECK(fabs(st.shift_time_error_s) < 0.05);
            } else {
                CHECK(!"replay");
            }
        } else {
            CHECK(!"load");
        }
        dct_measured_free(w);
        dct_measured_free(m);
        report_unlink_synth(prefix);
    }
    dct_model_destroy(model);
    dct_problem_free(problem);
    rmdir(dir);
}

int main(void)
{
    constructed_slips();
    first_sample_spike();
    tiny_records();
    exact_model_shift_time();
    return check_report("test_phase_events");
}
