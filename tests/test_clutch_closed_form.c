// SPDX-License-Identifier: MIT
/// Clutch logic against closed forms: a single engagement (constant mu, constant
/// torque), and a locked clutch that breaks away exactly when |T_lock| > T_hold.
#include <math.h>

#include "check.h"
#include "sim_fixture.h"

static void single_engagement_should_match_closed_form(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    CHECK(fixture_run(&f, "tests/problems/single_clutch.yaml", &opt) == DCT_OK);
    const double j1 = 0.385, j2 = 0.917, w10 = 150.0, drive = 23.7, tc = 0.613 * 1000.0 * 0.1;
    // Sliding: J1 w1' = T - Tc, J2 w2' = Tc; lock when w1 = w2.
    double a1 = (drive - tc) / j1, a2 = tc / j2;
    double t_lock = w10 / (a2 - a1);
    double w_lock = a2 * t_lock;
    const dct_sim_result *r = f.result;
    int lock_events = 0;
    double t_event = NAN;
    for (size_t i = 0; i < r->event_count; ++i) {
        if (r->events[i].clutch == 0 && r->events[i].mode_after == DCT_CLUTCH_LOCKED) {
            ++lock_events;
            t_event = r->events[i].time_s;
        }
    }
    CHECK(lock_events == 1);
    CHECK_NEAR(t_event, t_lock, 1e-7);
    // After lock both move together at T/(J1+J2), and the lock torque is -T J2/(J1+J2).
    size_t last = r->trace->row_count - 1;
    double t_end = fixture_col(&f, "time_s", last);
    double w_end = w_lock + drive / (j1 + j2) * (t_end - t_lock);
    CHECK_NEAR(fixture_col(&f, "J2_speed_rpm", last) * M_PI / 30.0, w_end, 1e-5);
    CHECK_NEAR(fixture_col(&f, "J1_speed_rpm", last) * M_PI / 30.0, w_end, 1e-5);
    CHECK_NEAR(fixture_col(&f, "c_torque_nm", last), -drive * j2 / (j1 + j2), 1e-6);
    // Mid-slip speeds follow the straight lines.
    for (size_t i = 0; i < r->trace->row_count; ++i) {
        double t = fixture_col(&f, "time_s", i);
        if (t > 0.2 && t < 0.21) {
            CHECK_NEAR(fixture_col(&f, "J1_speed_rpm", i) * M_PI / 30.0, w10 + a1 * t, 1e-6);
            CHECK_NEAR(fixture_col(&f, "J2_speed_rpm", i) * M_PI / 30.0, a2 * t, 1e-6);
        }
    }
    // Friction loss of a constant-torque engagement: Tc * integral |w_rel| dt = Tc w10 t_lock / 2.
    CHECK_NEAR(r->energy.friction_j, tc * w10 * t_lock / 2.0, 1e-4 * tc * w10 * t_lock);
    fixture_free(&f);
}

static void locked_clutch_should_break_away_at_its_capacity(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    CHECK(fixture_run(&f, "tests/problems/breakaway.yaml", &opt) == DCT_OK);
    const double j1 = 0.3, j2 = 0.7, amp = 80.0, freq = 0.5;
    const double hold = 1.2 * 0.4 * 500.0 * 0.1, slide = 0.4 * 500.0 * 0.1;
    // Locked: T_lock = -T J2/(J1+J2) (J1 driven, so the hub J2 lags: w_rel < 0 tendency).
    double t_break = asin(hold * (j1 + j2) / (j2 * amp)) / (2.0 * M_PI * freq);
    const dct_sim_result *r = f.result;
    int breaks = 0;
    double t_event = NAN, torque_at_break = NAN;
    for (size_t i = 0; i < r->event_count; ++i) {
        if (r->events[i].clutch == 0 && r->events[i].mode_before == DCT_CLUTCH_LOCKED) {
            ++breaks;
            if (breaks == 1) {
                t_event = r->events[i].time_s;
                torque_at_break = r->events[i].torque_nm;
                CHECK(r->events[i].mode_after == DCT_CLUTCH_SLIP_BWD);
            }
        }
    }
    CHECK(breaks == 1);
    CHECK_NEAR(t_event, t_break, 1e-7);
    CHECK_NEAR(torque_at_break, -hold, 1e-5);
    // Before the break the trace shows T_lock; after it the sliding torque -mu F arm.
    for (size_t i = 0; i < r->trace->row_count; ++i) {
        double t = fixture_col(&f, "time_s", i);
        double tq = fixture_col(&f, "c_torque_nm", i);
        if (t > 0.02 && t < t_break - 0.01) {
            CHECK_NEAR(tq, -amp * sin(2.0 * M_PI * freq * t) * j2 / (j1 + j2), 1e-6);
            CHECK(fabs(fixture_col(&f, "c_slip_rpm", i)) < 1e-6);
        }
        if (t > t_break + 0.01 && t < 0.55) {
            CHECK_NEAR(tq, -slide, 1e-9);
        }
    }
    fixture_free(&f);
}

int main(void)
{
    single_engagement_should_match_closed_form();
    locked_clutch_should_break_away_at_its_capacity();
    return check_report("test_clutch_closed_form");
}
