// SPDX-License-Identifier: MIT
/// The diagnosis's one random stream (synth noise and perturbation, blind-check draws, foreign
/// variants): splitmix64, small, seedable and the same on every platform.
#ifndef DCTCAL_DIAG_RNG_H
#define DCTCAL_DIAG_RNG_H

#include <stdint.h>

static inline uint64_t diag_rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/// Uniform in [lo, hi) from the top 53 bits.
static inline double diag_rng_uniform(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(diag_rng_next(s) >> 11) / 9007199254740992.0);
}

#endif
