// SPDX-License-Identifier: MIT
/// Dynamic programming over a curve's candidates (include/dctcal/smooth.h).
#include "dctcal/smooth.h"

#include "dctcal/labelmap.h"

#include <math.h>
#include <stdlib.h>

/// State of a partial path: its last candidate, and per variable the direction of its last
/// change (0 none yet, 1 down, 2 up) and whether it has reversed once.
enum {
    DIRS = 3,
    REVS = 2,
    PER_CANDIDATE = DIRS * REVS * DIRS * REVS
};

static size_t state_index(size_t cand, int d0, int r0, int d1, int r1)
{
    return ((cand * DIRS + (size_t)d0) * REVS + (size_t)r0) * DIRS * REVS + (size_t)d1 * REVS + (size_t)r1;
}

/// Best feasible cost of an entry (or best of all when none is feasible), and whether any is.
static double entry_best(const dct_smooth_entry *e, bool *any_feasible)
{
    double best = INFINITY, best_any = INFINITY;
    for (size_t c = 0; c < e->count; ++c) {
        best_any = fmin(best_any, e->candidates[c].cost);
        if (e->candidates[c].feasible) {
            best = fmin(best, e->candidates[c].cost);
        }
    }
    *any_feasible = isfinite(best);
    return *any_feasible ? best : best_any;
}

/// Own cost of a candidate at its entry: its cost, plus a breach when it is above the ratio,
/// and "impossible" (INFINITY) when infeasible where a feasible one exists.
static double own_cost(const dct_smooth_entry *e, size_t c, const dct_smooth_rules *r, unsigned *breach)
{
    bool any_feasible;
    double best = entry_best(e, &any_feasible);
    const dct_smooth_candidate *k = &e->candidates[c];
    *breach = 0;
    if (any_feasible && !k->feasible) {
        return INFINITY;
    }
    double lowest = INFINITY;
    for (size_t i = 0; i < e->count; ++i) {
        lowest = fmin(lowest, e->candidates[i].x[1]);
    }
    double v = k->cost + r->tie_weight * (k->x[1] - lowest) / e->range[1];
    if (best > 0.0 && k->cost > r->entry_cost_ratio * best * (1.0 + 1e-12)) {
        *breach = 1;
        v += r->breach_cost;
    }
    return v;
}

/// The change of variable v from candidate c0 of entry e0 to c1 of e1 as the tables store
/// them (dct_labelmap_stored: at the step, inside each row's bounds), so that round-off below
/// the step is no change.
static double stored_delta(const dct_smooth_entry *e0, size_t c0, const dct_smooth_entry *e1, size_t c1, int v,
                           double step)
{
    double a = dct_labelmap_stored(step, e0->candidates[c0].x[v], e0->lower[v], e0->lower[v] + e0->range[v]);
    double b = dct_labelmap_stored(step, e1->candidates[c1].x[v], e1->lower[v], e1->lower[v] + e1->range[v]);
    return b - a;
}

/// Direction update of one variable: the new direction, reversal flag and breach count.
static void step_direction(double delta, double tol, int d, int rev, unsigned max_rev, int *d_out, int *rev_out,
                           unsigned *breach)
{
    *d_out = d;
    *rev_out = rev;
    if (fabs(delta) <= tol) {
        return;
    }
    int nd = delta > 0.0 ? 2 : 1;
    if (d != 0 && nd != d) {
        if (rev >= (int)max_rev) {
            ++*breach; // one reversal too many: counted, the path goes on
        } else {
            *rev_out = rev + 1;
        }
    }
    *d_out = nd;
}

/// The rules a chosen path breaks, walked again (the same tests as the search).
static unsigned count_breaches(const dct_smooth_entry *entries, size_t n, const dct_smooth_rules *rules,
                               const size_t *choice)
{
    unsigned total = 0;
    int d[2] = {0, 0}, rev[2] = {0, 0};
    for (size_t i = 0; i < n; ++i) {
        unsigned b;
        own_cost(&entries[i], choice[i], rules, &b);
        total += b;
        if (i == 0) {
            continue;
        }
        for (int v = 0; v < 2; ++v) {
            double range = fmax(entries[i - 1].range[v], entries[i].range[v]);
            double delta = entries[i].candidates[choice[i]].x[v] - entries[i - 1].candidates[choice[i - 1]].x[v];
            if (fabs(delta) > rules->jump_fraction * range * (1.0 + 1e-9)) {
                ++total;
            }
            int nd, nr;
            double stored =
                stored_delta(&entries[i - 1], choice[i - 1], &entries[i], choice[i], v, rules->stored_step[v]);
            step_direction(stored, rules->direction_tie * range, d[v], rev[v], rules->max_reversals, &nd, &nr, &total);
            d[v] = nd;
            rev[v] = nr;
        }
    }
    return total;
}

dct_status dct_smooth_path(const dct_smooth_entry *entries, size_t n, const dct_smooth_rules *rules, size_t *choice,
                           unsigned *breaches)
{
    if (n == 0 || rules->max_reversals > 1) {
        return DCT_ERR_VALUE;
    }
    size_t total = 0;
    for (size_t i = 0; i < n; ++i) {
        if (entries[i].count == 0 || !(entries[i].range[0] > 0.0) || !(entries[i].range[1] > 0.0)) {
            return DCT_ERR_VALUE;
        }
        total += entries[i].count * PER_CANDIDATE;
    }
    double *value = malloc(total * sizeof *value);
    size_t *from = malloc(total * sizeof *from);
    size_t *offset = malloc(n * sizeof *offset);
    if (!value || !from || !offset) {
        free(value);
        free(from);
        free(offset);
        return DCT_ERR_NOMEM;
    }
    size_t off = 0;
    for (size_t i = 0; i < n; ++i) {
        offset[i] = off;
        off += entries[i].count * PER_CANDIDATE;
    }
    for (size_t k = 0; k < total; ++k) {
        value[k] = INFINITY;
        from[k] = (size_t)-1;
    }
    for (size_t c = 0; c < entries[0].count; ++c) {
        unsigned b;
        value[offset[0] + state_index(c, 0, 0, 0, 0)] = own_cost(&entries[0], c, rules, &b);
    }
    for (size_t i = 1; i < n; ++i) {
        const dct_smooth_entry *prev = &entries[i - 1], *cur = &entries[i];
        for (size_t c1 = 0; c1 < cur->count; ++c1) {
            unsigned own_breach;
            double own = own_cost(cur, c1, rules, &own_breach);
            if (!isfinite(own)) {
                continue;
            }
            const double *x1 = cur->candidates[c1].x;
            for (size_t s = 0; s < prev->count * PER_CANDIDATE; ++s) {
                double v0 = value[offset[i - 1] + s];
                if (!isfinite(v0)) {
                    continue;
                }
                size_t c0 = s / PER_CANDIDATE;
                int d0 = (int)(s / (REVS * DIRS * REVS) % DIRS), r0 = (int)(s / (DIRS * REVS) % REVS);
                int d1 = (int)(s / REVS % DIRS), r1 = (int)(s % REVS);
                const double *x0 = prev->candidates[c0].x;
                double step = 0.0;
                unsigned breach = 0;
                int nd[2], nr[2];
                for (int v = 0; v < 2; ++v) {
                    double range = fmax(prev->range[v], cur->range[v]);
                    double delta = x1[v] - x0[v];
                    step += (delta / range) * (delta / range);
                    if (fabs(delta) > rules->jump_fraction * range * (1.0 + 1e-9)) {
                        ++breach;
                    }
                    step_direction(stored_delta(prev, c0, cur, c1, v, rules->stored_step[v]),
                                   rules->direction_tie * range, v == 0 ? d0 : d1, v == 0 ? r0 : r1,
                                   rules->max_reversals, &nd[v], &nr[v], &breach);
                }
                double total_v = v0 + own + rules->weight * step + rules->breach_cost * breach;
                size_t k = offset[i] + state_index(c1, nd[0], nr[0], nd[1], nr[1]);
                if (total_v < value[k]) {
                    value[k] = total_v;
                    from[k] = s;
                }
            }
        }
    }
    size_t best_state = (size_t)-1;
    double best = INFINITY;
    for (size_t s = 0; s < entries[n - 1].count * PER_CANDIDATE; ++s) {
        if (value[offset[n - 1] + s] < best) {
            best = value[offset[n - 1] + s];
            best_state = s;
        }
    }
    dct_status st = DCT_OK;
    if (best_state == (size_t)-1) {
        st = DCT_ERR_VALUE; // no finite path: cannot happen with >= 1 candidate per entry
    } else {
        size_t s = best_state;
        for (size_t i = n; i-- > 0;) {
            choice[i] = s / PER_CANDIDATE;
            if (i > 0) {
                s = from[offset[i] + s];
            }
        }
        if (breaches) {
            *breaches = count_breaches(entries, n, rules, choice);
        }
    }
    free(value);
    free(from);
    free(offset);
    return st;
}
