// SPDX-License-Identifier: MIT
/// Private: the project's one wall clock for elapsed times (budgets, progress, benchmarks).
#ifndef DCTCAL_CLOCK_H
#define DCTCAL_CLOCK_H

/// Seconds on CLOCK_MONOTONIC: only differences mean anything (never steps back or jumps
/// with the date).
double dct_monotonic_s(void);

#endif
