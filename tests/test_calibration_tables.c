// SPDX-License-Identifier: MIT
/// The committed calibration (calibration/, README command 1's output) meets what a calibrator
/// signs: per torque level smooth curves over life (no jump above 25 % of the range between
/// neighbours, at most one reversal of direction), the table's cost within 1.03x of the best
/// costs found summed over a level and 1.10x at every entry, every feasible entry's clutch
/// capacity at its maximum pressure at least the reserve factor x the input torque, and the
/// DCM map holds the JSON's values on the JSON's axes.
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "dctcal/tables.h"
// The shared readers: this test uses the DCM part only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include "tables_read.h"
#pragma GCC diagnostic pop

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/// A value as the ECU stores it (problems/sedan_dct6.labels.yaml: 0.1 bar/s, 0.01 bar): the
/// nearest multiple of the step, one step back inside the row's bounds if rounding left them.
static double as_stored(double x, double step, double lo, double hi)
{
    double k = floor(x / step + 0.5) * step;
    if (k < lo && x >= lo) return k + step;
    if (k > hi && x <= hi) return k - step;
    return k;
}

/// Reversals of direction of a curve as stored (changes below 1e-9 of the range are no change).
static int reversals(const double *v, size_t n, double range)
{
    int count = 0, dir = 0;
    for (size_t i = 1; i < n; ++i) {
        double d = v[i] - v[i - 1];
        if (fabs(d) <= 1e-9 * range) continue;
        int nd = d > 0 ? 1 : -1;
        if (dir && nd != dir) ++count;
        dir = nd;
    }
    return count;
}

static void check_level(const json_t *life, size_t level, double reserve_factor)
{
    enum {
        MAX_LIFE = 64
    };
    double rise[MAX_LIFE], pmax[MAX_LIFE], range_r = 0, range_p = 0, cost = 0, best = 0;
    double rise_stored[MAX_LIFE], pmax_stored[MAX_LIFE]; // the directions the tables rule reads
    size_t n = 0;
    size_t i;
    json_t *row;
    json_array_foreach(life, i, row)
    {
        if ((size_t)num(row, "level") != level || n >= MAX_LIFE) continue;
        rise[n] = num(row, "rise_rate_bar_per_s");
        pmax[n] = num(row, "max_pressure_bar");
        rise_stored[n] =
            as_stored(rise[n], 0.1, num(row, "rise_rate_min_bar_per_s"), num(row, "rise_rate_max_bar_per_s"));
        pmax_stored[n] = as_stored(pmax[n], 0.01, num(row, "max_pressure_min_bar"), num(row, "max_pressure_max_bar"));
        double rr = num(row, "rise_rate_max_bar_per_s") - num(row, "rise_rate_min_bar_per_s");
        double pr = num(row, "max_pressure_max_bar") - num(row, "max_pressure_min_bar");
        if (n > 0) {
            // The tables' rule: the range of the two rows' bounds.
            CHECK(fabs(rise[n] - rise[n - 1]) <= DCT_TABLES_JUMP_FRACTION * fmax(rr, range_r) * (1 + 1e-9));
            CHECK(fabs(pmax[n] - pmax[n - 1]) <= DCT_TABLES_JUMP_FRACTION * fmax(pr, range_p) * (1 + 1e-9));
        }
        range_r = fmax(range_r, rr);
        range_p = fmax(range_p, pr);
        double c = num(row, "cost"), b = num(row, "best_cost");
        CHECK(b <= c);
        CHECK(c <= DCT_TABLES_ENTRY_COST_RATIO * b);
        cost += c;
        best += b;
        CHECK(json_is_true(json_object_get(row, "feasible")));
        CHECK(num(row, "capacity_ratio") >= reserve_factor * (1 - 1e-9));
        CHECK(num(row, "max_pressure_bar") >= num(row, "reserve_pressure_bar") * (1 - 1e-12));
        ++n;
    }
    CHECK(n >= DCT_TABLES_MIN_LIFE_POINTS);
    CHECK(cost <= DCT_TABLES_SUM_COST_RATIO * best);
    CHECK(reversals(rise_stored, n, range_r) <= DCT_TABLES_MAX_REVERSALS);
    CHECK(reversals(pmax_stored, n, range_p) <= DCT_TABLES_MAX_REVERSALS);
}

/// The DCM's map blocks: sizes, axes and every value as in the JSON, at the label map's
/// resolution (problems/sedan_dct6.labels.yaml: 0.1 bar/s, 0.01 bar), and no written maximum
/// pressure below its entry's torque-capacity reserve.
static void check_dcm(const char *text, const json_t *levels, const json_t *life, size_t n_life)
{
    static dcm_file d;
    CHECK(dcm_read(text, &d));
    CHECK(d.header_ok);
    const char *names[2] = {"DCT_K2_RiseRate_Map", "DCT_K2_MaxPressure_Map"};
    const char *keys[2] = {"rise_rate_bar_per_s", "max_pressure_bar"};
    const double resolution[2] = {0.1, 0.01};
    size_t nl = json_array_size(levels);
    for (int m = 0; m < 2; ++m) {
        const dcm_block *blk = dcm_find(&d, names[m]);
        CHECK(blk != NULL);
        if (!blk) continue;
        CHECK(blk->dims[0] == (int)nl && blk->dims[1] == (int)n_life);
        CHECK(blk->nx == (int)nl && blk->ny == (int)n_life && blk->nw == (int)(nl * n_life));
        for (size_t l = 0; l < nl && (int)l < blk->nx; ++l) {
            CHECK_NEAR(blk->x[l], num(json_array_get(levels, l), "input_torque_nm"), 1e-9);
        }
        size_t i;
        json_t *row;
        json_array_foreach(life, i, row)
        {
            size_t l = (size_t)num(row, "level"), k = i % n_life;
            if ((int)k >= blk->ny || (int)l >= blk->nx) continue;
            CHECK_NEAR(blk->y[k], num(row, "life_km"), 1e-9);
            // Rounded to the resolution, one step inward where rounding would cross a bound.
            double w = blk->w[k * nl + l];
            CHECK_NEAR(w, num(row, keys[m]), resolution[m] + 1e-9);
            if (m == 1) CHECK(w >= num(row, "reserve_pressure_bar") - 1e-9); // the flashed value keeps the reserve
        }
    }
}

int main(void)
{
    json_error_t err;
    json_t *root = json_load_file("calibration/calibration.json", 0, &err);
    CHECK(root != NULL);
    if (!root) return check_report("test_calibration_tables");
    const json_t *levels = json_object_get(root, "levels"), *life = json_object_get(root, "life");
    const json_t *prov = json_object_get(root, "provenance");
    CHECK(json_array_size(levels) >= 3);
    double factor = num(prov, "reserve_factor");
    CHECK(factor >= 1.0);
    for (size_t l = 0; l < json_array_size(levels); ++l) check_level(life, l, factor);
    // Stage rows (docs/calibration.md, step 3): in the default problem every stage shares its
    // search with a life point (0, 150 000 and 250 000 km hold the stages' own frictions), so
    // each stage row is the map's calibration at one of them, and within the entry rule of
    // its own best.
    const json_t *stages = json_object_get(root, "stages");
    CHECK(json_array_size(stages) == 3 * json_array_size(levels));
    for (size_t k = 0; k < json_array_size(stages); ++k) {
        const json_t *row = json_array_get(stages, k);
        CHECK(num(row, "best_cost") <= num(row, "cost"));
        CHECK(num(row, "cost") <= DCT_TABLES_ENTRY_COST_RATIO * num(row, "best_cost"));
        bool in_map = false;
        for (size_t i = 0; i < json_array_size(life); ++i) {
            const json_t *m = json_array_get(life, i);
            in_map |= num(m, "level") == num(row, "level") &&
                      num(m, "rise_rate_bar_per_s") == num(row, "rise_rate_bar_per_s") &&
                      num(m, "max_pressure_bar") == num(row, "max_pressure_bar") && num(m, "cost") == num(row, "cost");
        }
        CHECK(in_map);
    }
    // Full load is on the axis: the top level is within 10 % of the engine's 237 N m at the upshift.
    CHECK(num(json_array_get(levels, json_array_size(levels) - 1), "input_torque_nm") >= 0.9 * 237.0);
    FILE *f = fopen("calibration/calibration.dcm", "rb");
    CHECK(f != NULL);
    if (f) {
        static char dcm[1 << 20];
        size_t n = fread(dcm, 1, sizeof dcm - 1, f);
        dcm[n] = '\0';
        fclose(f);
        check_dcm(dcm, levels, life, json_array_size(life) / json_array_size(levels));
    }
    json_decref(root);
    return check_report("test_calibration_tables");
}
