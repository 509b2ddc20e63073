// SPDX-License-Identifier: MIT
/// The on-coming hub speed's RMS difference between two simulated traces, shared by
/// bench/bench_simulate.c and tests/test_erk_accuracy.c (tools/compare_runs.py does the same
/// on trace.csv files).
#ifndef DCTCAL_BENCH_TRACE_COMPARE_H
#define DCTCAL_BENCH_TRACE_COMPARE_H

#include <math.h>
#include <stddef.h>

#include "dctcal/sim.h"

/// RMS of a's minus b's even_hub_speed_rpm over the output-grid rows (spacing dt; event rows
/// skipped) both traces hold, from a's shift command to the earlier end; *rows gets how many
/// rows were compared (NAN when none).
static inline double hub_rms_difference(const dct_sim_result *a, const dct_sim_result *b, double dt, long *rows)
{
    int ca = dct_trace_column(a->trace, "even_hub_speed_rpm"), cb = dct_trace_column(b->trace, "even_hub_speed_rpm");
    size_t j = 0;
    double sum = 0.0;
    long n = 0;
    for (size_t i = 0; i < a->trace->row_count; ++i) {
        double t = dct_trace_at(a->trace, i, 0);
        if (fabs(t / dt - round(t / dt)) > 1e-6 || t < a->t_command_s || t > fmin(a->t_end_s, b->t_end_s)) {
            continue; // an event row, or outside the shift
        }
        while (j < b->trace->row_count && dct_trace_at(b->trace, j, 0) < t - 1e-12) ++j;
        if (j < b->trace->row_count && fabs(dct_trace_at(b->trace, j, 0) - t) <= 1e-12) {
            double d = dct_trace_at(a->trace, i, (size_t)ca) - dct_trace_at(b->trace, j, (size_t)cb);
            sum += d * d;
            ++n;
        }
    }
    *rows = n;
    return n ? sqrt(sum / (double)n) : NAN;
}

#endif
