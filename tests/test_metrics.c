// SPDX-License-Identifier: MIT
/// Shift-quality metrics (docs/metrics.md) on hand-built models, results and traces.
#include <stdlib.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/metrics.h"

#define PI 3.14159265358979323846

/* ---- detrended standard deviation -------------------------------------- */

static void detrended_std_should_give_amplitude_over_sqrt2_for_line_plus_cosine(void)
{
    /* A cosine centred on the sample set, over whole periods: it is orthogonal to
       both the constant and the centred time, so the LS line removes exactly the
       line and the residual is the cosine: std = A/sqrt(2). */
    enum {
        per_period = 40,
        periods = 25,
        n = per_period * periods
    };
    static double t[n], y[n];
    const double t0 = 0.7315, h = 2.5e-4, amp = 3.785;
    const double centre = t0 + 0.5 * (n - 1) * h, w = 2.0 * PI / (per_period * h);
    for (int i = 0; i < n; ++i) {
        t[i] = t0 + i * h;
        y[i] = 2385.0 + 1234.5 * t[i] + amp * cos(w * (t[i] - centre));
    }
    double s = dct_metrics_detrended_std(t, y, n);
    CHECK_NEAR(s / (amp / sqrt(2.0)), 1.0, 1e-6);
}

static void detrended_std_should_remove_trend_absorbed_part_of_a_sine(void)
{
    /* A sine starting at phase 0 over m whole periods is NOT orthogonal to the trend:
       the LS line absorbs part of it. Continuous limit: var = A^2 (1/2 - 3/(pi m)^2).
       A std about the mean would give A/sqrt(2); a wrong slope would give another value. */
    enum {
        per_period = 2000,
        periods = 2,
        n = per_period * periods
    };
    static double t[n], y[n];
    const double amp = 1.75, period = 0.02;
    for (int i = 0; i < n; ++i) {
        t[i] = (i + 0.5) * period / per_period;
        y[i] = amp * sin(2.0 * PI * t[i] / period);
    }
    double expected = amp * sqrt(0.5 - 3.0 / (PI * PI * periods * periods));
    CHECK_NEAR(dct_metrics_detrended_std(t, y, n) / expected, 1.0, 1e-5);
}

static void detrended_std_should_be_zero_for_a_line_and_invariant_to_trends(void)
{
    enum {
        n = 501
    };
    static double t[n], y[n], y2[n];
    for (int i = 0; i < n; ++i) {
        t[i] = 12.5 + i * 1e-4; /* offset times: raw sums would cancel */
        y[i] = 6000.0 - 2385.0 * t[i];
    }
    CHECK_NEAR(dct_metrics_detrended_std(t, y, n), 0.0, 1e-9);

    for (int i = 0; i < n; ++i) {
        y[i] = 0.37 * sin(977.0 * t[i]) + 0.11 * cos(3131.0 * t[i] + 0.3);
    }
    double base = dct_metrics_detrended_std(t, y, n);
    CHECK(base > 0.05);
    for (int i = 0; i < n; ++i) {
        y2[i] = y[i] + 4321.0;
    }
    CHECK_NEAR(dct_metrics_detrended_std(t, y2, n), base, 1e-9 * base);
    for (int i = 0; i < n; ++i) {
        y2[i] = y[i] + 4321.0 - 777.7 * (t[i] - 12.0);
    }
    CHECK_NEAR(dct_metrics_detrended_std(t, y2, n), base, 1e-9 * base);
}

static void detrended_std_should_be_nan_when_undefined(void)
{
    double t[3] = {0.1, 0.2, 0.3}, y[3] = {1.0, 5.0, 2.0};
    CHECK(isnan(dct_metrics_detrended_std(t, y, 0)));
    CHECK(isnan(dct_metrics_detrended_std(t, y, 1)));
    CHECK(isnan(dct_metrics_detrended_std(t, y, 2)));
    CHECK(isnan(dct_metrics_detrended_std(NULL, NULL, 0)));
    /* n = 3: LS line through (0.1,1),(0.2,5),(0.3,2): mean 8/3, slope 5, residuals
       -7/6, 7/3, -7/6 -> sqrt((49/36 + 196/36 + 49/36)/3) = 7/sqrt(18). */
    CHECK_NEAR(dct_metrics_detrended_std(t, y, 3), 7.0 / sqrt(18.0), 1e-12);
    double same_t[4] = {0.2, 0.2, 0.2, 0.2}, yy[4] = {1, 2, 3, 4};
    CHECK(isnan(dct_metrics_detrended_std(same_t, yy, 4)));
}

/* ---- metrics on a hand-built run --------------------------------------- */

/// A two-clutch model with three bodies, built on the stack like dct_model_create
/// would build it (only the fields the metrics read).
typedef struct fixture {
    dct_model model;
    dct_model_body bodies[3];
    dct_model_clutch clutches[2];
    dct_sim_result result;
    dct_slip_episode episodes[4];
} fixture;

enum {
    COL_TIME,
    COL_ENGINE,
    COL_ODD_HUB,
    COL_EVEN_HUB,
    COL_ODD_SLIP,
    COL_EVEN_SLIP,
    COL_EVEN_TORQUE,
    COL_EVEN_STATE,
    COL_COUNT
};

static const double DT = 1e-3;
static const double T_CMD = 0.2, T_SYNC = 0.5, T_END = 0.799;
static const double HUB_AMP = 2.5; /* rpm, cosine over the window */

/// Grid-row values. The on-coming (even) hub is a line plus a cosine over exactly 30
/// whole periods in [T_CMD, T_END] (600 samples), and garbage outside the window.
static void grid_row(int k, double *row)
{
    double t = k * DT;
    double centre = 0.5 * (T_CMD + T_END), w = 2.0 * PI * 50.0;
    row[COL_TIME] = t;
    row[COL_ENGINE] = 3000.0 - 500.0 * t;
    row[COL_ODD_HUB] = 3000.0 - 450.0 * t;
    if (k >= 200 && k <= 799) {
        row[COL_EVEN_HUB] = 1800.0 + 900.0 * t + HUB_AMP * cos(w * (t - centre));
    } else {
        row[COL_EVEN_HUB] = 5000.0 + 3000.0 * sin(77.0 * t); /* outside: must not count */
    }
    row[COL_ODD_SLIP] = 40.0;
    if (k < 500) {
        row[COL_EVEN_SLIP] = 900.0 - 1.8 * k;
    } else if (k <= 799) {
        row[COL_EVEN_SLIP] = (k % 2 == 0) ? 5.0 : -3.0; /* |.| mean 4, signed mean 1 */
    } else {
        row[COL_EVEN_SLIP] = 250.0;
    }
    row[COL_EVEN_TORQUE] = 180.0;
    row[COL_EVEN_STATE] = k < 500 ? 1.0 : 2.0;
}

static void append_event_pair(dct_trace *tr, double t, double hub, double slip)
{
    double row[COL_COUNT];
    grid_row(0, row);
    row[COL_TIME] = t;
    row[COL_EVEN_HUB] = hub;
    row[COL_EVEN_SLIP] = slip;
    dct_trace_append(tr, row); /* before the mode change */
    row[COL_EVEN_HUB] = hub + 1.0;
    dct_trace_append(tr, row); /* after: same time stamp */
}

static dct_trace *build_trace(void)
{
    const char *names[COL_COUNT] = {"time_s",       "engine_speed_rpm", "odd_hub_speed_rpm", "even_hub_speed_rpm",
                                    "odd_slip_rpm", "even_slip_rpm",    "even_torque_nm",    "even_state"};
    dct_trace *tr = dct_trace_create(COL_COUNT, names, 64);
    double row[COL_COUNT];
    for (int k = 0; k <= 1000; ++k) {
        grid_row(k, row);
        dct_trace_append(tr, row);
        /* Event rows with outlier values: off-grid pairs, and a pair at a grid
           instant (after the grid row). Any of them in the std or the end slip
           changes the result by far more than the tolerance. */
        if (k == 350) {
            append_event_pair(tr, 0.3504, 9000.0, 700.0);
        }
        if (k == 600) {
            append_event_pair(tr, 0.6, 9000.0, 700.0);
        }
        if (k == 650) {
            append_event_pair(tr, 0.65071, -4000.0, -900.0);
        }
    }
    return tr;
}

static void fixture_init(fixture *fx)
{
    memset(fx, 0, sizeof *fx);
    fx->model.solver.output_interval_s = DT;
    fx->model.metrics.stick_slip_hysteresis_radps = 0.5;
    fx->model.shift.post_shift_time_s = T_END - T_SYNC; /* the std window ends at t_sync + post */

    snprintf(fx->bodies[0].name, DCT_NAME_MAX, "engine");
    snprintf(fx->bodies[1].name, DCT_NAME_MAX, "odd_hub");
    snprintf(fx->bodies[2].name, DCT_NAME_MAX, "even_hub");
    snprintf(fx->clutches[0].name, DCT_NAME_MAX, "odd");
    fx->clutches[0].a = 0;
    fx->clutches[0].b = 1;
    snprintf(fx->clutches[1].name, DCT_NAME_MAX, "even");
    fx->clutches[1].a = 0;
    fx->clutches[1].b = 2;

    fx->model.body_count = 3;
    fx->model.clutch_count = 2;
    fx->model.bodies = fx->bodies;
    fx->model.clutches = fx->clutches;
    fx->model.engine_body = 0;
    fx->model.vehicle_body = -1;
    fx->model.off_going_clutch = 0;
    fx->model.on_coming_clutch = 1;

    dct_sim_result *r = &fx->result;
    r->status = DCT_OK;
    r->t_command_s = T_CMD;
    r->t_fill_end_s = 0.3;
    r->t_inertia_start_s = 0.35;
    r->t_sync_s = T_SYNC;
    r->t_first_lock_s = T_SYNC;
    r->t_end_s = T_END;
    r->synchronised = true;
    r->micro_slip_threshold_nm = 212.75;
    r->friction_loss_j[0] = 1234.5;
    r->friction_loss_j[1] = 678.25;
    r->friction_loss_j[2] = 1e6; /* beyond clutch_count: must be ignored */
    double peaks[4] = {0.1, 0.6, 3.0, 2.0};
    for (int i = 0; i < 4; ++i) {
        fx->episodes[i].start_s = 0.55 + 0.05 * i;
        fx->episodes[i].end_s = 0.56 + 0.05 * i;
        fx->episodes[i].peak_slip_radps = peaks[i];
    }
    r->episodes = fx->episodes;
    r->episode_count = 4;
    r->episode_capacity = 4;
    r->raw_lock_to_slip = 7; /* copied, not recomputed */
    r->trace = build_trace();
}

static void metrics_should_follow_the_documented_definitions(void)
{
    fixture fx;
    fixture_init(&fx);
    dct_metrics m;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);

    CHECK(m.synchronised);
    CHECK_NEAR(m.shift_time_s, 0.3, 1e-12);
    CHECK_NEAR(m.window_start_s, T_CMD, 0.0);
    CHECK_NEAR(m.window_end_s, T_END, 0.0);
    /* Only the 600 grid rows of the window: line removed, cosine left. */
    CHECK_NEAR(m.hub_speed_std_rpm, HUB_AMP / sqrt(2.0), 1e-6 * HUB_AMP);
    CHECK_NEAR(m.friction_loss_j, 1912.75, 1e-9);
    CHECK_NEAR(m.micro_slip_threshold_nm, 212.75, 0.0);
    CHECK(m.raw_lock_to_slip == 7);
    /* Hysteresis rule: count episodes with peak >= h (peaks 0.1, 0.6, 3.0, 2.0). */
    CHECK_NEAR(m.hysteresis_radps, 0.5, 0.0);
    CHECK(m.stick_slip_count == 3);
    const double h[DCT_METRICS_SENSITIVITY_POINTS] = {0.0, 0.25, 0.5, 1.0, 2.0, 5.0};
    const unsigned counts[DCT_METRICS_SENSITIVITY_POINTS] = {4, 3, 3, 2, 2, 0};
    for (int i = 0; i < DCT_METRICS_SENSITIVITY_POINTS; ++i) {
        CHECK_NEAR(m.sensitivity_hysteresis_radps[i], h[i], 0.0);
        CHECK(m.sensitivity_count[i] == counts[i]);
    }
    /* Mean |slip| over the 300 grid rows of [t_sync, t_end]: 150 x 5 and 150 x 3. */
    CHECK_NEAR(m.end_slip_rpm, 4.0, 1e-12);

    /* Hysteresis 1.0 from the problem: episodes 3.0 and 2.0 count. */
    fx.model.metrics.stick_slip_hysteresis_radps = 1.0;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    CHECK(m.stick_slip_count == 2);
    fx.model.metrics.stick_slip_hysteresis_radps = 3.0; /* peak == h counts */
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    CHECK(m.stick_slip_count == 1);

    dct_trace_destroy(fx.result.trace);
}

static void metrics_should_report_unsynchronised_shift_as_nan(void)
{
    fixture fx;
    fixture_init(&fx);
    fx.result.synchronised = false;
    fx.result.t_sync_s = NAN;
    dct_metrics m;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    CHECK(!m.synchronised);
    CHECK(isnan(m.shift_time_s));
    CHECK(isnan(m.end_slip_rpm));
    /* No metric on a shift that did not synchronise (docs/metrics.md, "Synchronisation"):
       the std and the loss of an unfinished shift describe no shift. */
    CHECK(isnan(m.hub_speed_std_rpm));
    CHECK(isnan(m.friction_loss_j));
    CHECK(m.stick_slip_count == 0 && isnan(m.stick_slip_soft));
    CHECK(m.raw_lock_to_slip == 7); /* a counter, kept */

    /* The flag decides even if a sync time was recorded. */
    fx.result.t_sync_s = T_SYNC;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    CHECK(isnan(m.shift_time_s));
    dct_trace_destroy(fx.result.trace);
}

static void metrics_should_reject_incomplete_inputs(void)
{
    fixture fx;
    fixture_init(&fx);
    dct_metrics m;
    dct_trace *tr = fx.result.trace;

    fx.model.on_coming_clutch = -1;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_ERR_VALUE);
    fx.model.on_coming_clutch = 1;

    fx.result.trace = NULL;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_ERR_VALUE);
    CHECK(isnan(m.hub_speed_std_rpm));
    CHECK_NEAR(m.friction_loss_j, 1912.75, 1e-9); /* trace-free metrics still filled */
    fx.result.trace = tr;

    snprintf(fx.bodies[2].name, DCT_NAME_MAX, "no_such_hub");
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_ERR_VALUE);
    snprintf(fx.bodies[2].name, DCT_NAME_MAX, "even_hub");

    fx.model.metrics.stick_slip_hysteresis_radps = -1.0;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_ERR_VALUE);
    fx.model.metrics.stick_slip_hysteresis_radps = 0.5;

    fx.result.t_command_s = NAN;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_ERR_VALUE);
    fx.result.t_command_s = T_CMD;

    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    dct_trace_destroy(tr);
}

/* ---- metrics.json ------------------------------------------------------- */

static char *read_all(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    static char buf[65536];
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[len] = '\0';
    return buf;
}

static void json_should_contain_every_key_and_write_nan_as_null(void)
{
    fixture fx;
    fixture_init(&fx);
    fx.result.synchronised = false;
    fx.result.rise_rate_bar_per_s = 18.5;
    fx.result.max_pressure_bar = 9.25;
    fx.result.mu_s = 0.131;
    fx.result.k_per_mps = -1e-5;
    fx.result.steps = 12345;
    fx.result.rhs_evals = 67890;
    fx.result.root_events = 42;
    fx.result.wall_time_s = 1.5;
    fx.result.energy.friction_j = 1912.75;
    fx.result.energy.constraint_j = INFINITY;
    snprintf(fx.result.message, sizeof fx.result.message, "line \"one\"\nback\\slash");
    dct_metrics m;
    CHECK(dct_metrics_compute(&fx.model, &fx.result, &m) == DCT_OK);
    CHECK(isnan(m.shift_time_s));

    char dir[] = "/tmp/dctcal_test_metrics.XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[256];
    snprintf(path, sizeof path, "%s/metrics.json", dir);
    CHECK(dct_metrics_write_json(&m, &fx.result, "sedan \"dct6\"", "early", "full", path) == DCT_OK);
    const char *text = read_all(path);
    CHECK(text != NULL);
    if (text != NULL) {
        const char *keys[] = {"\"shift_time_s\": null",
                              "\"hub_speed_std_rpm\": ",
                              " \"stick_slip_count\": null",
                              "\"friction_loss_J\": null",
                              "\"sync_reason\": null",
                              "\"self_excitation_rpm\": null",
                              "\"shuffle_rpm\": null",
                              "\"mesh_dynamic_factor\": {}",
                              "\"mesh_local_factor\": {}",
                              "\"mesh_local_factor_max\": null",
                              "\"mesh_separations\": {}",
                              "\"hub_speed_dip_rpm\": null",
                              "\"slip_reversal\": null",
                              "\"band_entries\": 0",
                              "\"handover_share_min\": null",
                              "\"raw_lock_to_slip\": 7",
                              "\"end_slip_rpm\": null",
                              "\"micro_slip_threshold_Nm\": 212.75",
                              "\"synchronised\": false",
                              "\"window_start_s\": 0.2",
                              "\"window_end_s\": 0.79",
                              "\"stick_slip_hysteresis_radps\": 0.5",
                              "\"stick_slip_sensitivity\": [",
                              "\"hysteresis_radps\": 5",
                              " \"count\": null",
                              "\"rise_rate_bar_per_s\": 18.5",
                              "\"max_pressure_bar\": 9.25",
                              "\"fidelity\": \"full\"",
                              "\"stage\": \"early\"",
                              "\"problem\": \"sedan \\\"dct6\\\"\"",
                              "\"mu_s\": 0.13",
                              "\"k_per_mps\": -1",
                              "\"steps\": 12345",
                              "\"rhs_evals\": 67890",
                              "\"root_events\": 42",
                              "\"wall_time_s\": 1.5",
                              "\"energy\": {",
                              "\"source_work_J\": 0",
                              "\"kinetic_start_J\"",
                              "\"kinetic_end_J\"",
                              "\"potential_start_J\"",
                              "\"potential_end_J\"",
                              "\"damping_J\"",
                              "\"friction_J\": 1912.75",
                              "\"road_J\"",
                              "\"constraint_J\": null",
                              "\"status\": \"DCT_OK\"",
                              "\"message\": \"line \\\"one\\\"\\nback\\\\slash\""};
        for (size_t i = 0; i < sizeof keys / sizeof keys[0]; ++i) {
            CHECK_STR_CONTAINS(text, keys[i]);
        }
        CHECK(strstr(text, "nan") == NULL && strstr(text, "NaN") == NULL && strstr(text, "inf") == NULL);
        /* Balanced braces and brackets, closing only at the very end (one object). */
        int depth = 0, in_str = 0, closed_early = 0;
        for (const char *p = text; *p; ++p) {
            if (in_str) {
                if (*p == '\\') {
                    ++p;
                } else if (*p == '"') {
                    in_str = 0;
                }
                continue;
            }
            if (*p == '"') {
                in_str = 1;
            } else if (*p == '{' || *p == '[') {
                ++depth;
            } else if (*p == '}' || *p == ']') {
                --depth;
                closed_early |= depth <= 0 && strcmp(p, "}\n") != 0;
            }
        }
        CHECK(depth == 0 && !closed_early && !in_str);
        CHECK(text[0] == '{');
    }

    /* Without a result: its fields are null, the metrics still written. */
    CHECK(dct_metrics_write_json(&m, NULL, NULL, NULL, "fast", path) == DCT_OK);
    text = read_all(path);
    CHECK(text != NULL);
    if (text != NULL) {
        CHECK_STR_CONTAINS(text, "\"steps\": null");
        CHECK_STR_CONTAINS(text, "\"problem\": null");
        CHECK_STR_CONTAINS(text, "\"friction_loss_J\": null");
        CHECK_STR_CONTAINS(text, "\"band_entries\": null");
    }
    unlink(path);

    snprintf(path, sizeof path, "%s/missing/metrics.json", dir);
    CHECK(dct_metrics_write_json(&m, &fx.result, "p", "s", "full", path) == DCT_ERR_IO);
    CHECK(access(path, F_OK) != 0);
    CHECK(rmdir(dir) == 0); /* empty: no temporary left behind */
    dct_trace_destroy(fx.result.trace);
}

int main(void)
{
    detrended_std_should_give_amplitude_over_sqrt2_for_line_plus_cosine();
    detrended_std_should_remove_trend_absorbed_part_of_a_sine();
    detrended_std_should_be_zero_for_a_line_and_invariant_to_trends();
    detrended_std_should_be_nan_when_undefined();
    metrics_should_follow_the_documented_definitions();
    metrics_should_report_unsynchronised_shift_as_nan();
    metrics_should_reject_incomplete_inputs();
    json_should_contain_every_key_and_write_nan_as_null();
    return check_report("test_metrics");
}
