// SPDX-License-Identifier: MIT
/// Both clutches locked at once (tie-up): the two lock constraints are solved together,
/// and their torques are the closed-form reactions of a rigid body. A ring of locked
/// clutches is a dependent constraint set and must be reported.
#include <math.h>

#include "check.h"
#include "sim_fixture.h"

static void tie_up_should_share_the_load_exactly(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    CHECK(fixture_run(&f, "tests/problems/tie_up.yaml", &opt) == DCT_OK);
    const double j0 = 0.2, j1 = 0.05, j2 = 0.08, drive = 30.0, w0 = 50.0;
    double alpha = drive / (j0 + j1 + j2);
    const dct_sim_result *r = f.result;
    CHECK(r->event_count == 0); // locked from the start, never breaks away
    for (size_t i = 0; i < r->trace->row_count; ++i) {
        double t = fixture_col(&f, "time_s", i);
        CHECK(fixture_col(&f, "a_state", i) == DCT_CLUTCH_LOCKED);
        CHECK(fixture_col(&f, "b_state", i) == DCT_CLUTCH_LOCKED);
        // Each hub is accelerated only through its own clutch (the link is never twisted).
        CHECK_NEAR(fixture_col(&f, "a_torque_nm", i), -j1 * alpha, 1e-7);
        CHECK_NEAR(fixture_col(&f, "b_torque_nm", i), -j2 * alpha, 1e-7);
        CHECK_NEAR(fixture_col(&f, "hub2_speed_rpm", i) * M_PI / 30.0, w0 + alpha * t, 1e-7);
    }
    fixture_free(&f);
}

static void locked_ring_should_be_reported(void)
{
    fixture f = {0};
    dct_run_options opt = dct_run_options_default();
    dct_status st = fixture_run(&f, "tests/problems/locked_loop.yaml", &opt);
    CHECK(st == DCT_ERR_SINGULAR);
    CHECK_STR_CONTAINS(f.result->message, "loop");
    fixture_free(&f);
}

int main(void)
{
    tie_up_should_share_the_load_exactly();
    locked_ring_should_be_reported();
    return check_report("test_tie_up");
}
