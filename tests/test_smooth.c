// SPDX-License-Identifier: MIT
/// The map smoothing (include/dctcal/smooth.h): the dynamic programme against an exhaustive
/// search over every path, and each rule on a curve built to break it.
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "dctcal/smooth.h"

enum {
    N_ENTRIES = 6,
    N_CAND = 4
};

static const dct_smooth_rules RULES = {0.25, 1, 1.10, 0.02, 1e3, 1e-4, {0.0, 0.0}, 1e-9};

/// A value as the ECU stores it, written out apart from the library: the nearest multiple of
/// the step (values here are positive), moved one step back inside the bounds if it left them.
static double as_stored(double x, double step, double lo, double hi)
{
    if (step <= 0.0) return x;
    double k = floor(x / step + 0.5) * step;
    if (k < lo && x >= lo) return k + step;
    if (k > hi && x <= hi) return k - step;
    return k;
}

/// The rules counted on a path, written out independently of the library.
static unsigned path_breaches(const dct_smooth_entry *e, size_t n, const size_t *c, const dct_smooth_rules *r)
{
    unsigned b = 0;
    int dir[2] = {0, 0}, rev[2] = {0, 0};
    for (size_t i = 0; i < n; ++i) {
        double best = INFINITY;
        for (size_t k = 0; k < e[i].count; ++k) {
            if (e[i].candidates[k].feasible) best = fmin(best, e[i].candidates[k].cost);
        }
        if (e[i].candidates[c[i]].cost > r->entry_cost_ratio * best * (1 + 1e-12)) ++b;
        if (i == 0) continue;
        for (int v = 0; v < 2; ++v) {
            double range = fmax(e[i].range[v], e[i - 1].range[v]);
            double a = e[i - 1].candidates[c[i - 1]].x[v], z = e[i].candidates[c[i]].x[v], d = z - a;
            if (fabs(d) > r->jump_fraction * range * (1 + 1e-9)) ++b;
            // the direction as stored: each value at the step, kept inside its row's bounds
            double stored = as_stored(z, r->stored_step[v], e[i].lower[v], e[i].lower[v] + e[i].range[v]) -
                            as_stored(a, r->stored_step[v], e[i - 1].lower[v], e[i - 1].lower[v] + e[i - 1].range[v]);
            if (fabs(stored) <= 1e-9 * range) continue;
            int nd = stored > 0 ? 1 : -1;
            if (dir[v] != 0 && nd != dir[v]) {
                if (rev[v] >= (int)r->max_reversals)
                    ++b;
                else
                    ++rev[v];
            }
            dir[v] = nd;
        }
    }
    return b;
}

/// The objective the library minimises, written out: summed cost, the tie term, the change
/// penalty and the breaches; INFINITY for an infeasible candidate where a feasible one exists.
static double path_objective(const dct_smooth_entry *e, size_t n, const size_t *c, const dct_smooth_rules *r)
{
    double v = 0.0;
    for (size_t i = 0; i < n; ++i) {
        const dct_smooth_candidate *k = &e[i].candidates[c[i]];
        bool any = false;
        double lowest = INFINITY;
        for (size_t j = 0; j < e[i].count; ++j) {
            any = any || e[i].candidates[j].feasible;
            lowest = fmin(lowest, e[i].candidates[j].x[1]);
        }
        if (any && !k->feasible) return INFINITY;
        v += k->cost + r->tie_weight * (k->x[1] - lowest) / e[i].range[1];
        if (i > 0) {
            for (int q = 0; q < 2; ++q) {
                double range = fmax(e[i].range[q], e[i - 1].range[q]);
                double d = (k->x[q] - e[i - 1].candidates[c[i - 1]].x[q]) / range;
                v += r->weight * d * d;
            }
        }
    }
    return v + r->breach_cost * path_breaches(e, n, c, r);
}

/// Exhaustive search: the least objective over all N_CAND^N_ENTRIES paths.
static double brute_force(const dct_smooth_entry *e, const dct_smooth_rules *r)
{
    size_t c[N_ENTRIES];
    double best = INFINITY;
    size_t total = 1;
    for (int i = 0; i < N_ENTRIES; ++i) total *= N_CAND;
    for (size_t code = 0; code < total; ++code) {
        size_t x = code;
        for (int i = 0; i < N_ENTRIES; ++i) {
            c[i] = x % N_CAND;
            x /= N_CAND;
        }
        best = fmin(best, path_objective(e, N_ENTRIES, c, r));
    }
    return best;
}

/// A deterministic pseudo-random curve: costs near 0.5, some candidates infeasible.
static void random_curve(unsigned seed, dct_smooth_candidate cand[N_ENTRIES][N_CAND], dct_smooth_entry *e)
{
    srand(seed);
    for (int i = 0; i < N_ENTRIES; ++i) {
        for (int k = 0; k < N_CAND; ++k) {
            cand[i][k].x[0] = 5.0 + 35.0 * rand() / (double)RAND_MAX;
            cand[i][k].x[1] = 3.0 + 5.0 * rand() / (double)RAND_MAX;
            cand[i][k].cost = 0.5 + 0.1 * rand() / (double)RAND_MAX;
            cand[i][k].feasible = k == 0 || rand() % 4 != 0;
        }
        e[i] = (dct_smooth_entry){cand[i], N_CAND, {35.0, 5.0}, {5.0, 3.0}};
    }
}

/// The programme finds the exhaustive optimum, and the breaches it reports are those counted.
static void test_matches_exhaustive_search(void)
{
    for (unsigned seed = 1; seed <= 40; ++seed) {
        dct_smooth_candidate cand[N_ENTRIES][N_CAND];
        dct_smooth_entry e[N_ENTRIES];
        random_curve(seed, cand, e);
        size_t choice[N_ENTRIES];
        unsigned breaches = 99;
        CHECK(dct_smooth_path(e, N_ENTRIES, &RULES, choice, &breaches) == DCT_OK);
        double got = path_objective(e, N_ENTRIES, choice, &RULES), best = brute_force(e, &RULES);
        CHECK_NEAR(got, best, 1e-9 * fabs(best));
        CHECK(breaches == path_breaches(e, N_ENTRIES, choice, &RULES));
        // The same with directions read at a stored step coarse enough to merge some values.
        dct_smooth_rules stepped = RULES;
        stepped.stored_step[0] = 2.0;
        stepped.stored_step[1] = 0.5;
        // every other curve on the half-step grid, where rounding is decided at the tie
        for (int i = 0; seed % 2 == 0 && i < N_ENTRIES; ++i) {
            for (int k = 0; k < N_CAND; ++k) {
                cand[i][k].x[0] = 1.0 * round(cand[i][k].x[0]);
                cand[i][k].x[1] = 0.25 * round(cand[i][k].x[1] / 0.25);
            }
        }
        CHECK(dct_smooth_path(e, N_ENTRIES, &stepped, choice, &breaches) == DCT_OK);
        got = path_objective(e, N_ENTRIES, choice, &stepped);
        best = brute_force(e, &stepped);
        CHECK_NEAR(got, best, 1e-9 * fabs(best));
        CHECK(breaches == path_breaches(e, N_ENTRIES, choice, &stepped));
    }
}

/// Each entry's best calibration, whose rise rate wiggles by less than the table's 0.1 bar/s
/// step (40 -> 39.9996 -> 40) before one real dip (39.5 -> 39.6 -> 40): stored, that is one
/// reversal, so the path keeps every entry's best. Read from the unrounded values it is three,
/// and the path leaves the best calibrations for a worse, monotone detour (the default problem's
/// 60 N m maps did so: 6.7 bar where 3.0 bar was cheaper at every entry).
static void test_wiggles_below_the_stored_step_are_no_reversal(void)
{
    const double rise[N_ENTRIES] = {40.0, 39.9996, 40.0, 39.53, 39.57, 40.0};
    dct_smooth_candidate cand[N_ENTRIES][N_CAND];
    dct_smooth_entry e[N_ENTRIES];
    for (int i = 0; i < N_ENTRIES; ++i) {
        cand[i][0] = (dct_smooth_candidate){{rise[i], 3.0}, 0.545, true};
        cand[i][1] = (dct_smooth_candidate){{40.0 - i, 3.0}, 0.560, true}; // monotone, 2.7 % worse
        cand[i][2] = (dct_smooth_candidate){{rise[i], 6.7}, 0.546, true};
        cand[i][3] = (dct_smooth_candidate){{20.0, 8.0}, 0.700, true};
        e[i] = (dct_smooth_entry){cand[i], N_CAND, {35.0, 5.0}, {5.0, 3.0}};
    }
    dct_smooth_rules stored = RULES;
    stored.stored_step[0] = 0.1;
    stored.stored_step[1] = 0.01;
    size_t choice[N_ENTRIES];
    unsigned breaches = 99;
    CHECK(dct_smooth_path(e, N_ENTRIES, &stored, choice, &breaches) == DCT_OK);
    CHECK(breaches == 0);
    for (int i = 0; i < N_ENTRIES; ++i) CHECK(choice[i] == 0);
    // Unrounded, keeping every best would break the reversal rule twice: the path does not.
    CHECK(dct_smooth_path(e, N_ENTRIES, &RULES, choice, &breaches) == DCT_OK);
    bool all_best = true;
    for (int i = 0; i < N_ENTRIES; ++i) all_best = all_best && choice[i] == 0;
    CHECK(!all_best);
}

/// Per-entry optima that jump between the ends of the range, with a near-best candidate in the
/// middle: the smooth path takes the middle where the jump rule demands it, and no rule breaks.
static void test_jumps_are_avoided(void)
{
    dct_smooth_candidate cand[N_ENTRIES][N_CAND];
    dct_smooth_entry e[N_ENTRIES];
    for (int i = 0; i < N_ENTRIES; ++i) {
        double end = i % 2 ? 40.0 : 5.0;
        cand[i][0] = (dct_smooth_candidate){{end, 4.0}, 0.50, true};  // the entry's own optimum
        cand[i][1] = (dct_smooth_candidate){{22.5, 4.0}, 0.52, true}; // 4 % dearer, mid-range
        cand[i][2] = (dct_smooth_candidate){{end, 4.0}, 0.50, false}; // infeasible twin
        cand[i][3] = (dct_smooth_candidate){{22.5, 4.0}, 0.60, true}; // 20 % dearer: beyond 1.10
        e[i] = (dct_smooth_entry){cand[i], N_CAND, {35.0, 5.0}, {5.0, 3.0}};
    }
    size_t choice[N_ENTRIES];
    unsigned breaches = 99;
    CHECK(dct_smooth_path(e, N_ENTRIES, &RULES, choice, &breaches) == DCT_OK);
    CHECK(breaches == 0);
    double sum = 0.0, best_sum = 0.0;
    for (int i = 0; i < N_ENTRIES; ++i) {
        CHECK(choice[i] == 0 || choice[i] == 1); // never the infeasible or the too dear one
        sum += cand[i][choice[i]].cost;
        best_sum += 0.50;
        if (i > 0) CHECK(fabs(cand[i][choice[i]].x[0] - cand[i - 1][choice[i - 1]].x[0]) <= 0.25 * 35.0);
    }
    // 5 -> 40 is a full-range jump: every neighbour pair needs one mid-range entry at least.
    CHECK(sum > best_sum);
    CHECK(sum <= 1.10 * best_sum);
}

/// A zig-zag of per-entry optima: at most one reversal of direction survives per variable.
static void test_reversals_are_limited(void)
{
    dct_smooth_candidate cand[N_ENTRIES][N_CAND];
    dct_smooth_entry e[N_ENTRIES];
    for (int i = 0; i < N_ENTRIES; ++i) {
        double zig = 4.0 + (i % 2 ? 0.5 : 0.0);
        cand[i][0] = (dct_smooth_candidate){{20.0, zig}, 0.500, true};
        cand[i][1] = (dct_smooth_candidate){{20.0, 4.25}, 0.505, true};
        cand[i][2] = (dct_smooth_candidate){{20.0 + i, 4.25}, 0.506, true};
        cand[i][3] = (dct_smooth_candidate){{20.0, 8.0}, 0.700, true};
        e[i] = (dct_smooth_entry){cand[i], N_CAND, {35.0, 5.0}, {5.0, 3.0}};
    }
    size_t choice[N_ENTRIES];
    unsigned breaches = 99;
    CHECK(dct_smooth_path(e, N_ENTRIES, &RULES, choice, &breaches) == DCT_OK);
    CHECK(breaches == 0);
    CHECK(path_breaches(e, N_ENTRIES, choice, &RULES) == 0);
    int reversals = 0, dir = 0;
    for (int i = 1; i < N_ENTRIES; ++i) {
        double d = cand[i][choice[i]].x[1] - cand[i - 1][choice[i - 1]].x[1];
        if (fabs(d) < 1e-9) continue;
        int nd = d > 0 ? 1 : -1;
        if (dir && nd != dir) ++reversals;
        dir = nd;
    }
    CHECK(reversals <= 1);
}

/// The reserve floor 3.112403569 bar is off the 0.01 bar grid: the ECU stores a maximum
/// pressure on it as 3.12 (rounding to 3.11 would cross the floor), so 3.118, 3.1124, 3.13,
/// 3.12 is stored 3.12, 3.12, 3.13, 3.12: one reversal. A plain rounding reads 3.12, 3.11,
/// 3.13, 3.12, two reversals, and would break the rule.
static void test_directions_are_read_inside_the_row_bounds(void)
{
    const double p[4] = {3.118, 3.112403569, 3.13, 3.12};
    dct_smooth_candidate cand[4];
    dct_smooth_entry e[4];
    for (int i = 0; i < 4; ++i) {
        cand[i] = (dct_smooth_candidate){{30.0, p[i]}, 0.5, true};
        double floor_p = i == 1 ? 3.112403569 : 3.0;
        e[i] = (dct_smooth_entry){&cand[i], 1, {35.0, 8.0 - floor_p}, {5.0, floor_p}};
    }
    dct_smooth_rules stored = RULES;
    stored.stored_step[1] = 0.01;
    size_t choice[4];
    unsigned breaches = 99;
    CHECK(dct_smooth_path(e, 4, &stored, choice, &breaches) == DCT_OK);
    CHECK(breaches == 0);
    CHECK(path_breaches(e, 4, choice, &stored) == 0);
    // The same values at full precision: down, up, down.
    CHECK(dct_smooth_path(e, 4, &RULES, choice, &breaches) == DCT_OK);
    CHECK(breaches == 1);
}

/// Equal costs: the lower maximum pressure wins; a cost gap above the tie weight wins over it.
static void test_tie_rule(void)
{
    dct_smooth_candidate c[3] = {{{30.0, 7.0}, 0.5, true}, {{30.0, 4.0}, 0.5, true}, {{30.0, 5.0}, 0.5, true}};
    dct_smooth_entry e = {c, 3, {35.0, 5.0}, {5.0, 3.0}};
    size_t choice = 9;
    CHECK(dct_smooth_path(&e, 1, &RULES, &choice, NULL) == DCT_OK);
    CHECK(choice == 1);
    c[2].cost = 0.5 - 1e-3; // a real gain (10x the tie weight) beats the lower pressure
    CHECK(dct_smooth_path(&e, 1, &RULES, &choice, NULL) == DCT_OK);
    CHECK(choice == 2);
}

/// An entry with no feasible candidate keeps its best infeasible one; bad input is refused.
static void test_edges(void)
{
    dct_smooth_candidate c[2] = {{{30.0, 7.0}, 100.0, false}, {{30.0, 4.0}, 50.0, false}};
    dct_smooth_entry e = {c, 2, {35.0, 5.0}, {5.0, 3.0}};
    size_t choice = 9;
    CHECK(dct_smooth_path(&e, 1, &RULES, &choice, NULL) == DCT_OK);
    CHECK(choice == 1);
    CHECK(dct_smooth_path(&e, 0, &RULES, &choice, NULL) == DCT_ERR_VALUE);
    dct_smooth_entry empty = {c, 0, {35.0, 5.0}, {5.0, 3.0}};
    CHECK(dct_smooth_path(&empty, 1, &RULES, &choice, NULL) == DCT_ERR_VALUE);
    dct_smooth_entry flat = {c, 2, {35.0, 0.0}, {5.0, 3.0}};
    CHECK(dct_smooth_path(&flat, 1, &RULES, &choice, NULL) == DCT_ERR_VALUE);
    dct_smooth_rules two = RULES;
    two.max_reversals = 2;
    CHECK(dct_smooth_path(&e, 1, &two, &choice, NULL) == DCT_ERR_VALUE);
}

int main(void)
{
    test_matches_exhaustive_search();
    test_jumps_are_avoided();
    test_reversals_are_limited();
    test_wiggles_below_the_stored_step_are_no_reversal();
    test_directions_are_read_inside_the_row_bounds();
    test_tie_rule();
    test_edges();
    return check_report("test_smooth");
}
