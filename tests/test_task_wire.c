// SPDX-License-Identifier: MIT
/// The MPI batch's wire format (src/calibrate/task_wire.h): a task result and an evaluation
/// record read back bit-identical (NaN, -0.0, every trial), and a truncated or foreign buffer
/// refused instead of misread.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "calibrate/task_wire.h"
#include "check.h"

/// A record of high-entropy values, NaN and -0.0 included (the store folds -0.0; the wire must not).
static void fill_eval(dct_eval *e, double seed)
{
    memset(e, 0, sizeof *e);
    e->x[0] = 23.785 + seed;
    e->x[1] = -0.0;
    e->hub_speed_std_rpm = NAN;
    e->stick_slip_count = 7u;
    e->friction_loss_j = 2385.125 * seed;
    e->shift_time_s = 0.4137;
    e->cost = 0.55501 + seed;
    e->smooth_cost = 1e-300;
    e->g[0] = -1234.5;
    e->g[1] = nextafter(0.0, 1.0);
    e->feasible = true;
    e->status = DCT_ERR_SOLVER;
    e->wall_s = 0.0213;
    snprintf(e->reason, sizeof e->reason, "CVODE flag -3 at t = %.3g s", seed);
}

static void task_wire_should_round_trip_a_result(void)
{
    dct_calib_task a, b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    a.status = DCT_ERR_TIMEOUT;
    snprintf(a.message, sizeof a.message, "life_75000.2km interrupted");
    snprintf(a.search.method, sizeof a.search.method, "nlopt:GN_DIRECT_L");
    a.search.found = true;
    a.search.feasible = false;
    fill_eval(&a.search.best, 1.5);
    fill_eval(&a.search.final, 2.25);
    a.search.n_evals = 57;
    a.search.n_cache_hits = 3;
    a.search.n_resumed = 2;
    a.search.n_failed = 1;
    a.search.wall_s = 12.75;
    a.search.stop_reason = DCT_SEARCH_STOP_BUDGET;
    snprintf(a.search.method_status, sizeof a.search.method_status, "GN_DIRECT_L: MAXEVAL_REACHED");
    a.search.seed = 20201ul;
    a.search.n_trials = 5;
    a.search.trials = calloc(5, sizeof *a.search.trials);
    for (size_t i = 0; i < 5; ++i) {
        fill_eval(&a.search.trials[i].eval, (double)i * 0.37);
        a.search.trials[i].cache_hit = i % 2 == 1;
        a.search.trials[i].phase = (dct_search_phase)(i % 2);
    }
    fill_eval(&a.full, 3.125);
    a.have_full = true;
    b.same_as = 4; // not part of a result: stays
    dct_wire_buffer w = {NULL, 0, 0, false};
    CHECK(dct_wire_pack_result(&w, &a) == DCT_OK);
    size_t used = 0;
    CHECK(dct_wire_unpack_result(w.data, w.size, &b, &used) == DCT_OK);
    CHECK(used == w.size);
    CHECK(b.status == a.status && strcmp(b.message, a.message) == 0 && b.same_as == 4);
    CHECK(strcmp(b.search.method, a.search.method) == 0 && b.search.found && !b.search.feasible);
    CHECK(memcmp(&b.search.best, &a.search.best, sizeof a.search.best) == 0);
    CHECK(memcmp(&b.search.final, &a.search.final, sizeof a.search.final) == 0);
    CHECK(memcmp(&b.full, &a.full, sizeof a.full) == 0 && b.have_full);
    CHECK(b.search.n_evals == 57 && b.search.n_cache_hits == 3 && b.search.n_resumed == 2 && b.search.n_failed == 1);
    CHECK(b.search.wall_s == 12.75 && b.search.stop_reason == DCT_SEARCH_STOP_BUDGET && b.search.seed == 20201ul);
    CHECK(strcmp(b.search.method_status, a.search.method_status) == 0);
    CHECK(b.search.n_trials == 5);
    for (size_t i = 0; i < 5 && b.search.n_trials == 5; ++i) {
        CHECK(memcmp(&b.search.trials[i].eval, &a.search.trials[i].eval, sizeof(dct_eval)) == 0);
        CHECK(b.search.trials[i].cache_hit == a.search.trials[i].cache_hit);
        CHECK(b.search.trials[i].phase == a.search.trials[i].phase);
    }
    CHECK(signbit(b.search.best.x[1]) && isnan(b.search.best.hub_speed_std_rpm));
    // Every truncation is refused and leaves no trials behind.
    for (size_t cut = 0; cut < w.size; cut += 7) {
        dct_calib_task c;
        memset(&c, 0, sizeof c);
        CHECK(dct_wire_unpack_result(w.data, cut, &c, &used) == DCT_ERR_VALUE);
        CHECK(c.search.trials == NULL);
    }
    w.data[0] ^= 0xFF; // not a result
    CHECK(dct_wire_unpack_result(w.data, w.size, &b, &used) == DCT_ERR_VALUE);
    dct_wire_buffer_free(&w);
    dct_search_result_clear(&a.search);
    dct_search_result_clear(&b.search);
}

static void task_wire_should_round_trip_an_evaluation(void)
{
    dct_eval e, back;
    fill_eval(&e, 0.618);
    dct_wire_buffer w = {NULL, 0, 0, false};
    CHECK(dct_wire_pack_eval(&w, "life:75000.2@fast", &e) == DCT_OK);
    CHECK(dct_wire_pack_u64(&w, 123456789012ull) == DCT_OK);
    char label[DCT_WIRE_LABEL_MAX];
    size_t used = 0, used2 = 0;
    unsigned long long v = 0;
    CHECK(dct_wire_unpack_eval(w.data, w.size, label, sizeof label, &back, &used) == DCT_OK);
    CHECK(strcmp(label, "life:75000.2@fast") == 0 && memcmp(&e, &back, sizeof e) == 0);
    CHECK(dct_wire_unpack_u64(w.data + used, w.size - used, &v, &used2) == DCT_OK && v == 123456789012ull);
    CHECK(dct_wire_unpack_eval(w.data, used - 1, label, sizeof label, &back, &used) == DCT_ERR_VALUE);
    char tiny[4];
    CHECK(dct_wire_unpack_eval(w.data, w.size, tiny, sizeof tiny, &back, &used) == DCT_ERR_VALUE);
    dct_wire_buffer_free(&w);
}

int main(void)
{
    task_wire_should_round_trip_a_result();
    task_wire_should_round_trip_an_evaluation();
    return check_report("test_task_wire");
}
