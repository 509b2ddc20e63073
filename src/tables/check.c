// SPDX-License-Identifier: MIT
// The hygiene check of a table set (docs/tables.md, "Hygiene"): errors stop every write,
// warnings travel with the files.
#include <assert.h>
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "tables/tables_impl.h"

typedef struct checker {
    finding_fn emit;
    void *ctx;
    unsigned errors;
    unsigned warnings;
} checker;

DCT_PRINTF(3, 4)
static void finding(checker *c, severity sev, const char *fmt, ...)
{
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (sev == SEV_ERROR) {
        ++c->errors;
    } else {
        ++c->warnings;
    }
    if (c->emit) {
        c->emit(c->ctx, sev, text);
    }
}

static bool is_identifier(const char *s, bool allow_leading_digit)
{
    if (!s || !*s) {
        return false;
    }
    for (const char *p = s; *p; ++p) {
        char ch = *p;
        bool alpha = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || ch == '_';
        bool digit = ch >= '0' && ch <= '9';
        if (!alpha && !(digit && (p != s || allow_leading_digit))) {
            return false;
        }
    }
    return true;
}

/// "level 1 (160.0 N m)", for messages.
static const char *level_name(char *buf, size_t size, const dct_tables *t, size_t l)
{
    char n[NUM_BUF];
    snprintf(buf, size, "level %zu (%s N m)", l, dct_tables_fmt_num(n, t->levels[l].input_torque_nm));
    return buf;
}

/// "level 0 (80.0 N m) stage row 1 'metaphase'" or "level 0 (80.0 N m) life row 3 (150000.0 km)".
static const char *row_name(char *buf, size_t size, const dct_tables *t, bool is_stage, size_t l, size_t i)
{
    char lv[64], n[NUM_BUF];
    level_name(lv, sizeof lv, t, l);
    if (is_stage) {
        const char *stage = stage_row(t, l, i)->stage;
        if (stage) {
            snprintf(buf, size, "%s stage row %zu '%.64s'", lv, i, stage);
        } else {
            snprintf(buf, size, "%s stage row %zu", lv, i);
        }
    } else {
        snprintf(buf, size, "%s life row %zu (%s km)", lv, i, dct_tables_fmt_num(n, life_row(t, l, i)->life_km));
    }
    return buf;
}

/* ---- provenance and levels --------------------------------------------- */

static void require_text(checker *c, const char *what, const char *s)
{
    if (!s || !s[0]) {
        finding(c, SEV_ERROR, "provenance: %s is missing, expected a non-empty string", what);
    }
}

static void check_provenance(checker *c, const dct_tables *t)
{
    require_text(c, "problem name", t->problem);
    require_text(c, "method name", t->method);
    if (!t->fidelity || (strcmp(t->fidelity, "fast") != 0 && strcmp(t->fidelity, "full") != 0)) {
        finding(c, SEV_ERROR, "provenance: fidelity = '%.32s', expected \"fast\" or \"full\"",
                dct_tables_str_or(t->fidelity, "(null)"));
    }
    if (t->label_prefix && t->label_prefix[0] && !is_identifier(t->label_prefix, false)) {
        finding(c, SEV_ERROR, "label_prefix = '%.64s', expected [A-Za-z_][A-Za-z0-9_]* (it starts every DCM/CDFX name)",
                t->label_prefix);
    }
    const dct_tables_provenance *p = &t->provenance;
    require_text(c, "created_utc", p->created_utc);
    require_text(c, "version", p->version);
    require_text(c, "problem_path", p->problem_path);
    const char *h = p->problem_sha256;
    if (!h || strlen(h) != 64 || strspn(h, "0123456789abcdef") != 64) {
        finding(c, SEV_ERROR, "provenance: problem_sha256 = '%.80s', expected 64 lower-case hex digits",
                dct_tables_str_or(h, "(null)"));
    }
    const struct {
        const char *name;
        double value, min;
    } numbers[] = {
        {"weight_hub_speed_std", p->weight_hub_speed_std, 0.0},
        {"weight_stick_slip", p->weight_stick_slip, 0.0},
        {"weight_friction_loss", p->weight_friction_loss, 0.0},
        {"weight_shift_time", p->weight_shift_time, 0.0},
        {"weight_self_excitation", p->weight_self_excitation, 0.0},
        {"weight_shuffle", p->weight_shuffle, 0.0},
        {"reserve_factor", p->reserve_factor, 1.0},
        {"smoothing_weight", p->smoothing_weight, 0.0},
    };
    char v[NUM_BUF], m[NUM_BUF];
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; ++i) {
        if (!isfinite(numbers[i].value) || numbers[i].value < numbers[i].min) {
            finding(c, SEV_ERROR, "provenance: %s = %s, expected a finite number >= %s", numbers[i].name,
                    dct_tables_fmt_num(v, numbers[i].value), dct_tables_fmt_num(m, numbers[i].min));
        }
    }
}

/// The levels; false when the table set has no usable shape (nothing more is checked).
static bool check_levels(checker *c, const dct_tables *t)
{
    if (t->level_count == 0 || !t->levels) {
        finding(c, SEV_ERROR, "levels: none given, expected at least one input-torque level");
        return false;
    }
    char who[64], a[NUM_BUF], b[NUM_BUF];
    for (size_t l = 0; l < t->level_count; ++l) {
        const dct_tables_level *lv = &t->levels[l];
        snprintf(who, sizeof who, "level %zu", l);
        const struct {
            const char *name;
            double value;
            bool positive;
        } fields[] = {
            {"input_torque_nm", lv->input_torque_nm, true},
            {"throttle", lv->throttle, false},
            {"ref_hub_speed_std_rpm", lv->ref_hub_speed_std_rpm, true},
            {"ref_stick_slip_count", lv->ref_stick_slip_count, true},
            {"ref_friction_loss_J", lv->ref_friction_loss_j, true},
            {"ref_shift_time_s", lv->ref_shift_time_s, true},
            {"max_friction_loss_J", lv->max_friction_loss_j, true},
            {"max_shift_time_s", lv->max_shift_time_s, true},
        };
        for (size_t i = 0; i < sizeof fields / sizeof fields[0]; ++i) {
            double x = fields[i].value;
            if (!isfinite(x) || (fields[i].positive ? !(x > 0.0) : (x < 0.0 || x > 1.0))) {
                finding(c, SEV_ERROR, "%s: %s = %s, expected %s", who, fields[i].name, dct_tables_fmt_num(a, x),
                        fields[i].positive ? "a finite number > 0" : "a number in [0, 1]");
            }
        }
        if (l > 0 && !(lv->input_torque_nm > t->levels[l - 1].input_torque_nm)) {
            finding(c, SEV_ERROR, "levels: input torque not strictly increasing at level %zu: %s N m after %s N m", l,
                    dct_tables_fmt_num(a, lv->input_torque_nm),
                    dct_tables_fmt_num(b, t->levels[l - 1].input_torque_nm));
        }
    }
    bool usable = true;
    if (t->level_count > DCT_TABLES_MAX_AXIS_POINTS || t->life_count > DCT_TABLES_MAX_AXIS_POINTS) {
        finding(c, SEV_ERROR, "levels: %zu levels and %zu life points, expected at most %d each (ECU axis sizes)",
                t->level_count, t->life_count, DCT_TABLES_MAX_AXIS_POINTS);
        usable = false;
    }
    if (t->stage_count == 0 || !t->stage_rows) {
        finding(c, SEV_ERROR, "stage rows: none given, expected one per named life stage (>= 1) at every level");
        usable = false;
    }
    if (t->life_count > 0 && !t->life_rows) {
        finding(c, SEV_ERROR, "life rows: life_count = %zu but no rows given", t->life_count);
        usable = false;
    }
    return usable;
}

/* ---- rows -------------------------------------------------------------- */

/// A value within DCT_TABLES_ON_BOUND_FRACTION of its range from a bound: a warning naming it.
static void check_on_bound(checker *c, const dct_tables_row *row, const char *who)
{
    char x[NUM_BUF], b[NUM_BUF];
    for (variable v = VAR_RISE_RATE; v < VAR_COUNT; ++v) {
        double lo, hi, val = dct_tables_value(row, v);
        dct_tables_bounds_of(row, v, &lo, &hi);
        double near = DCT_TABLES_ON_BOUND_FRACTION * (hi - lo);
        bool lower = val - lo <= near, upper = hi - val <= near;
        if (!lower && !upper) {
            continue;
        }
        double bound = lower ? lo : hi;
        bool reserve =
            lower && v == VAR_MAX_PRESSURE && fabs(lo - row->reserve_pressure_bar) <= 1e-12 * fmax(1.0, fabs(lo));
        finding(c, SEV_WARNING, "%s: %s = %s at its %s bound %s %s (%s)", who, dct_tables_variables[v].column,
                dct_tables_fmt_num(x, val), lower ? "lower" : "upper", dct_tables_fmt_num(b, bound),
                dct_tables_variables[v].unit, reserve ? "torque-capacity reserve" : "search bound");
    }
}

static void check_row(checker *c, const dct_tables *t, bool is_stage, size_t l, size_t i)
{
    const dct_tables_row *row = is_stage ? stage_row(t, l, i) : life_row(t, l, i);
    char who[224], a[NUM_BUF], b[NUM_BUF], v[NUM_BUF];
    row_name(who, sizeof who, t, is_stage, l, i);
    if (row->level != l) {
        finding(c, SEV_ERROR, "%s: level = %u, expected %zu (rows are level-major)", who, row->level, l);
    }
    const struct {
        const char *column;
        double value;
        bool non_negative;
    } fields[] = {
        {"life_km", is_stage ? 0.0 : row->life_km, true},
        {"rise_rate_bar_per_s", row->rise_rate_bar_per_s, false},
        {"max_pressure_bar", row->max_pressure_bar, false},
        {"cost", row->cost, false},
        {"best_cost", row->best_cost, false},
        {"best_rise_rate_bar_per_s", row->best_rise_rate_bar_per_s, false},
        {"best_max_pressure_bar", row->best_max_pressure_bar, false},
        {"hub_speed_std_rpm", row->hub_speed_std_rpm, true},
        {"friction_loss_J", row->friction_loss_j, true},
        {"shift_time_s", row->shift_time_s, true},
        {"reserve_pressure_bar", row->reserve_pressure_bar, true},
        {"capacity_ratio", row->capacity_ratio, true},
        {"cost_hub_speed_std", row->terms.hub_speed_std, false},
        {"cost_stick_slip", row->terms.stick_slip, false},
        {"cost_friction_loss", row->terms.friction_loss, false},
        {"cost_shift_time", row->terms.shift_time, false},
        {"rise_rate_min_bar_per_s", row->bounds.rise_rate_min_bar_per_s, false},
        {"rise_rate_max_bar_per_s", row->bounds.rise_rate_max_bar_per_s, false},
        {"max_pressure_min_bar", row->bounds.max_pressure_min_bar, false},
        {"max_pressure_max_bar", row->bounds.max_pressure_max_bar, false},
    };
    bool all_finite = true;
    for (size_t k = 0; k < sizeof fields / sizeof fields[0]; ++k) {
        if (!isfinite(fields[k].value)) {
            finding(c, SEV_ERROR, "%s: %s = %s, expected a finite number", who, fields[k].column,
                    dct_tables_fmt_num(v, fields[k].value));
            all_finite = false;
        } else if (fields[k].non_negative && fields[k].value < 0.0) {
            finding(c, SEV_ERROR, "%s: %s = %s, expected >= 0", who, fields[k].column,
                    dct_tables_fmt_num(v, fields[k].value));
        }
    }
    if (!all_finite) {
        return; // comparisons with NaN would only repeat the finding
    }
    bool bounds_ok = true;
    for (variable q = VAR_RISE_RATE; q < VAR_COUNT; ++q) {
        double lo, hi, x = dct_tables_value(row, q);
        dct_tables_bounds_of(row, q, &lo, &hi);
        const char *col = dct_tables_variables[q].column, *unit = dct_tables_variables[q].unit;
        if (!(lo < hi)) {
            finding(c, SEV_ERROR, "%s: bounds of %s are [%s, %s], expected min < max", who, col,
                    dct_tables_fmt_num(a, lo), dct_tables_fmt_num(b, hi));
            bounds_ok = false;
        } else if (x < lo || x > hi) {
            finding(c, SEV_ERROR, "%s: %s = %s is outside its bounds [%s, %s] %s", who, col, dct_tables_fmt_num(v, x),
                    dct_tables_fmt_num(a, lo), dct_tables_fmt_num(b, hi), unit);
            bounds_ok = false;
        }
    }
    if (row->best_cost > row->cost) {
        finding(c, SEV_ERROR, "%s: best_cost = %s exceeds cost = %s, expected the lowest cost found (<= cost)", who,
                dct_tables_fmt_num(a, row->best_cost), dct_tables_fmt_num(b, row->cost));
    }
    // The reserve: an error on a row that claims to be feasible, a warning on one that is not
    // (its infeasibility is reported already). The tolerance absorbs round-off when the
    // maximum pressure sits exactly on the reserve pressure.
    const double factor = t->provenance.reserve_factor;
    if (isfinite(factor) && row->capacity_ratio < factor * (1.0 - 1e-9)) {
        finding(c, row->feasible ? SEV_ERROR : SEV_WARNING,
                "%s: capacity_ratio = %s is below the reserve factor %s (clutch capacity at max_pressure_bar = %s bar "
                "against the input torque), expected >= %s",
                who, dct_tables_fmt_num(v, row->capacity_ratio), dct_tables_fmt_num(a, factor),
                dct_tables_fmt_num(b, row->max_pressure_bar), dct_tables_fmt_num(a, factor));
    }
    if (!row->feasible) {
        finding(c, SEV_WARNING, "%s: the calibration is marked infeasible (feasible = 0)", who);
    }
    if (bounds_ok) {
        check_on_bound(c, row, who);
    }
}

static void check_stages(checker *c, const dct_tables *t)
{
    for (size_t s = 0; s < t->stage_count; ++s) {
        const char *name = stage_row(t, 0, s)->stage;
        if (!is_identifier(name, true)) {
            finding(c, SEV_ERROR,
                    "stage row %zu: stage = '%.64s', expected a name of [A-Za-z0-9_]+ (it becomes part of DCM/CDFX "
                    "names)",
                    s, dct_tables_str_or(name, "(null)"));
            continue;
        }
        for (size_t j = 0; j < s; ++j) {
            const char *other = stage_row(t, 0, j)->stage;
            if (other && strcmp(other, name) == 0) {
                finding(c, SEV_ERROR, "stage row %zu: stage '%.64s' repeats stage row %zu, expected unique names", s,
                        name, j);
            }
        }
        for (size_t l = 1; l < t->level_count; ++l) {
            const char *here = stage_row(t, l, s)->stage;
            if (!here || strcmp(here, name) != 0) {
                finding(c, SEV_ERROR,
                        "level %zu stage row %zu: stage = '%.64s', expected '%.64s' (every level has the "
                        "stages of level 0, in the same order)",
                        l, s, dct_tables_str_or(here, "(null)"), name);
            }
        }
    }
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t s = 0; s < t->stage_count; ++s) {
            check_row(c, t, true, l, s);
        }
    }
}

static void check_life_axis(checker *c, const dct_tables *t)
{
    char a[NUM_BUF], b[NUM_BUF], s[NUM_BUF], e[NUM_BUF];
    const size_t n = t->life_count;
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < n; ++i) {
            if (!isfinite(life_row(t, l, i)->life_km)) {
                return; // already reported; ordering of NaN means nothing
            }
        }
    }
    for (size_t i = 1; i < n; ++i) {
        double x0 = life_row(t, 0, i - 1)->life_km, x1 = life_row(t, 0, i)->life_km;
        if (!(x1 > x0)) {
            finding(c, SEV_ERROR, "life rows: life axis not strictly increasing at life row %zu: %s km after %s km", i,
                    dct_tables_fmt_num(b, x1), dct_tables_fmt_num(a, x0));
        }
    }
    double first = life_row(t, 0, 0)->life_km, last = life_row(t, 0, n - 1)->life_km;
    if (first > DCT_TABLES_LIFE_START_KM || last < DCT_TABLES_LIFE_END_KM) {
        finding(c, SEV_ERROR, "life rows: life axis spans %s .. %s km, expected it to span %s .. %s km",
                dct_tables_fmt_num(a, first), dct_tables_fmt_num(b, last),
                dct_tables_fmt_num(s, DCT_TABLES_LIFE_START_KM), dct_tables_fmt_num(e, DCT_TABLES_LIFE_END_KM));
    }
    for (size_t l = 1; l < t->level_count; ++l) {
        for (size_t i = 0; i < n; ++i) {
            if (life_row(t, l, i)->life_km != life_row(t, 0, i)->life_km) {
                finding(c, SEV_ERROR,
                        "level %zu life row %zu: life_km = %s, expected %s km (every level has the life "
                        "axis of level 0)",
                        l, i, dct_tables_fmt_num(a, life_row(t, l, i)->life_km),
                        dct_tables_fmt_num(b, life_row(t, 0, i)->life_km));
            }
        }
    }
}

/// False when the life rows hold an error (the shape and cost warnings then mean nothing).
static bool check_life(checker *c, const dct_tables *t)
{
    if (t->life_count < DCT_TABLES_MIN_LIFE_POINTS) {
        finding(c, SEV_ERROR, "life rows: %zu life points, expected at least %d", t->life_count,
                DCT_TABLES_MIN_LIFE_POINTS);
    }
    const unsigned before = c->errors;
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            check_row(c, t, false, l, i);
        }
    }
    if (t->life_count > 0) {
        check_life_axis(c, t);
    }
    return c->errors == before && t->life_count >= 2;
}

/* ---- shape and cost warnings ------------------------------------------- */

/// Reversals of direction and jumps between life neighbours of one curve at one level.
static void check_curve_shape(checker *c, const dct_tables *t, size_t l, variable q)
{
    const size_t n = t->life_count;
    const char *col = dct_tables_variables[q].column, *unit = dct_tables_variables[q].unit;
    char lv[64], x0[NUM_BUF], x1[NUM_BUF], y0[NUM_BUF], y1[NUM_BUF], lim[NUM_BUF];
    level_name(lv, sizeof lv, t, l);
    double env_lo = INFINITY, env_hi = -INFINITY;
    for (size_t i = 0; i < n; ++i) {
        double lo, hi;
        dct_tables_bounds_of(life_row(t, l, i), q, &lo, &hi);
        env_lo = fmin(env_lo, lo);
        env_hi = fmax(env_hi, hi);
    }
    // Directions are read from the values the ECU stores (written at the label map's
    // resolution, inside each row's bounds), as the smoothing reads them: a change that rounds
    // away is none. Differences smaller than the tie are optimiser round-off, not a direction.
    const double tie = DCT_TABLES_DIRECTION_TIE * (env_hi - env_lo);
    dct_labelmap m;
    dct_tables_labels(t, &m);
    const dct_labelmap_output *out =
        &m.outputs[q == VAR_RISE_RATE ? DCT_LABELMAP_RISE_RATE_MAP : DCT_LABELMAP_MAX_PRESSURE_MAP];
    int last_sign = 0;
    unsigned reversals = 0;
    char where[512] = "";
    size_t o = 0;
    for (size_t i = 1; i < n; ++i) {
        const dct_tables_row *r0 = life_row(t, l, i - 1), *r1 = life_row(t, l, i);
        double a = dct_tables_value(r0, q), b = dct_tables_value(r1, q), d = b - a;
        double stored = dct_tables_written_value(out, r1, q) - dct_tables_written_value(out, r0, q);
        if (fabs(stored) > tie) {
            int sign = stored > 0.0 ? 1 : -1;
            if (last_sign != 0 && sign != last_sign) {
                ++reversals;
                int w =
                    snprintf(where + o, sizeof where - o, "%s%s km (%s)", o ? ", " : "",
                             dct_tables_fmt_num(x0, r0->life_km), sign > 0 ? "falling -> rising" : "rising -> falling");
                o += w > 0 && (size_t)w < sizeof where - o ? (size_t)w : 0;
            }
            last_sign = sign;
        }
        double lo0, hi0, lo1, hi1;
        dct_tables_bounds_of(r0, q, &lo0, &hi0);
        dct_tables_bounds_of(r1, q, &lo1, &hi1);
        double limit = DCT_TABLES_JUMP_FRACTION * (fmax(hi0, hi1) - fmin(lo0, lo1));
        if (fabs(d) > limit) {
            finding(c, SEV_WARNING,
                    "%s: curve %s vs life_km jumps between life %s km and %s km: %s -> %s %s, more than %.0f %% of the "
                    "variable's range (limit %s %s)",
                    lv, col, dct_tables_fmt_num(x0, r0->life_km), dct_tables_fmt_num(x1, r1->life_km),
                    dct_tables_fmt_num(y0, a), dct_tables_fmt_num(y1, b), unit, 100.0 * DCT_TABLES_JUMP_FRACTION,
                    dct_tables_fmt_num(lim, limit), unit);
        }
    }
    if (reversals > DCT_TABLES_MAX_REVERSALS) {
        finding(c, SEV_WARNING, "%s: curve %s vs life_km reverses direction %u times, expected at most %d: at %s", lv,
                col, reversals, DCT_TABLES_MAX_REVERSALS, where);
    }
}

/// The table's cost against the best cost any search found, per entry and summed per level.
static void check_costs(checker *c, const dct_tables *t)
{
    char who[224], a[NUM_BUF], b[NUM_BUF], r[NUM_BUF], lim[NUM_BUF];
    for (size_t l = 0; l < t->level_count; ++l) {
        double sum = 0.0, best = 0.0;
        for (int kind = 0; kind < 2; ++kind) {
            const bool is_stage = kind == 0;
            const size_t n = is_stage ? t->stage_count : t->life_count;
            for (size_t i = 0; i < n; ++i) {
                const dct_tables_row *row = is_stage ? stage_row(t, l, i) : life_row(t, l, i);
                if (!is_stage) {
                    sum += row->cost;
                    best += row->best_cost;
                }
                if (row->best_cost > 0.0 && row->cost > DCT_TABLES_ENTRY_COST_RATIO * row->best_cost) {
                    finding(c, SEV_WARNING, "%s: cost = %s is %s x best_cost = %s, expected at most %s x",
                            row_name(who, sizeof who, t, is_stage, l, i), dct_tables_fmt_num(a, row->cost),
                            dct_tables_fmt_num(r, row->cost / row->best_cost), dct_tables_fmt_num(b, row->best_cost),
                            dct_tables_fmt_num(lim, DCT_TABLES_ENTRY_COST_RATIO));
                }
            }
        }
        if (best > 0.0 && sum > DCT_TABLES_SUM_COST_RATIO * best) {
            char lv[64];
            finding(c, SEV_WARNING,
                    "%s: the life rows' summed cost %s is %s x their summed best_cost %s, expected at most %s x",
                    level_name(lv, sizeof lv, t, l), dct_tables_fmt_num(a, sum), dct_tables_fmt_num(r, sum / best),
                    dct_tables_fmt_num(b, best), dct_tables_fmt_num(lim, DCT_TABLES_SUM_COST_RATIO));
        }
    }
}

/* ---- the label map ----------------------------------------------------- */

static void check_limits(checker *c, const dct_tables *t, const dct_labelmap *m, bool is_stage, size_t l, size_t i)
{
    const dct_tables_row *row = is_stage ? stage_row(t, l, i) : life_row(t, l, i);
    char who[224], name[LABEL_BUF], v[NUM_BUF], w[NUM_BUF], a[NUM_BUF], b[NUM_BUF], r[NUM_BUF];
    for (variable q = VAR_RISE_RATE; q < VAR_COUNT; ++q) {
        dct_labelmap_output_id id =
            is_stage ? dct_tables_variables[q].stage_output : dct_tables_variables[q].map_output;
        const dct_labelmap_output *out = &m->outputs[id];
        double x = dct_tables_value(row, q), written = dct_tables_written_value(out, row, q);
        // The row's bounds are constraints (the maximum pressure's lower bound is the torque-
        // capacity reserve): a value within them must not be written outside them, which a
        // resolution with no multiple inside the bounds would do.
        double lo, hi;
        dct_tables_bounds_of(row, q, &lo, &hi);
        if (x >= lo && x <= hi && !(written >= lo && written <= hi)) {
            dct_labelmap_output_name(m, id, row->stage, name, sizeof name);
            finding(c, SEV_ERROR,
                    "%s: %s = %s is written %s at the resolution %s %s of %s, outside its bounds [%s, %s] %s "
                    "(label map %s)",
                    row_name(who, sizeof who, t, is_stage, l, i), dct_tables_variables[q].column,
                    dct_tables_fmt_num(v, x), dct_tables_fmt_num(w, written), dct_tables_fmt_num(r, out->resolution),
                    out->unit, name, dct_tables_fmt_num(a, lo), dct_tables_fmt_num(b, hi), out->unit, m->source);
        }
        if (!out->has_limits || (x >= out->min && x <= out->max && written >= out->min && written <= out->max)) {
            continue;
        }
        dct_labelmap_output_name(m, id, row->stage, name, sizeof name);
        finding(c, SEV_ERROR,
                "%s: %s = %s (written %s) is outside the physical limits [%s, %s] %s of %s (label map %s)",
                row_name(who, sizeof who, t, is_stage, l, i), dct_tables_variables[q].column, dct_tables_fmt_num(v, x),
                dct_tables_fmt_num(w, written), dct_tables_fmt_num(a, out->min), dct_tables_fmt_num(b, out->max),
                out->unit, name, m->source);
    }
}

/// Every name written to DCM/CDFX once: an ECU has one object per name.
/// The label names of every output (the shared axes, the maps, each stage's curves): each at most
/// DCT_LABELMAP_NAME_MAX bytes and none given twice. Each fault through `fault` (one line each).
/// A label as DCM, CDFX and A2L take it: [A-Za-z_][A-Za-z0-9_.]* (docs/tables.md).
static bool label_identifier(const char *s)
{
    if (!(isalpha((unsigned char)s[0]) || s[0] == '_')) return false;
    for (const char *p = s + 1; *p; ++p)
        if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '.')) return false;
    return true;
}

static void check_label_names(const dct_labelmap *m, const char *const *stages, size_t stage_count,
                              void (*fault)(void *user, const char *text), void *user)
{
    enum {
        MAX_NAMES = 4 + 2 * DCT_TABLES_MAX_STAGES
    };
    char names[MAX_NAMES][LABEL_BUF], text[1024];
    size_t n = 0;
    for (int a = 0; a < DCT_LABELMAP_AXIS_COUNT; ++a) {
        if (m->axes[a].kind == DCT_LABELMAP_AXIS_SHARED) {
            snprintf(names[n++], LABEL_BUF, "%s", m->axes[a].name);
        }
    }
    for (int id = DCT_LABELMAP_RISE_RATE_MAP; id <= DCT_LABELMAP_MAX_PRESSURE_MAP; ++id) {
        dct_labelmap_output_name(m, (dct_labelmap_output_id)id, NULL, names[n++], LABEL_BUF);
    }
    for (size_t s = 0; s < stage_count && n + 2 <= MAX_NAMES; ++s) {
        for (int id = DCT_LABELMAP_RISE_RATE_STAGE_CURVE; id <= DCT_LABELMAP_MAX_PRESSURE_STAGE_CURVE; ++id) {
            if (!dct_labelmap_output_name(m, (dct_labelmap_output_id)id, stages[s], names[n], LABEL_BUF)) {
                snprintf(text, sizeof text, "label map %s: the name of %s for stage '%.64s' is longer than %d bytes",
                         m->source, dct_labelmap_output_key((dct_labelmap_output_id)id), stages[s],
                         DCT_LABELMAP_NAME_MAX);
                fault(user, text);
            } else if (!label_identifier(names[n])) {
                // A stage name may start with a digit ("1st"): "{stage}_RR" then does not.
                snprintf(text, sizeof text,
                         "label map %s: the name of %s for stage '%.64s' is %.160s: expected a label of the form "
                         "[A-Za-z_][A-Za-z0-9_.]* once the stage is put in (docs/tables.md)",
                         m->source, dct_labelmap_output_key((dct_labelmap_output_id)id), stages[s], names[n]);
                fault(user, text);
            }
            ++n;
        }
    }
    if (stage_count * 2 + 4 > MAX_NAMES) {
        snprintf(text, sizeof text, "stage rows: %zu stages, expected at most %d", stage_count, (MAX_NAMES - 4) / 2);
        fault(user, text);
    }
    for (size_t i = 1; i < n; ++i) {
        for (size_t j = 0; j < i; ++j) {
            if (names[i][0] && strcmp(names[i], names[j]) == 0) {
                snprintf(text, sizeof text, "label map %s: the name %s is given to two outputs, expected unique names",
                         m->source, names[i]);
                fault(user, text);
                break;
            }
        }
    }
}

static void checker_fault(void *user, const char *text)
{
    finding(user, SEV_ERROR, "%s", text);
}

static void check_names(checker *c, const dct_tables *t, const dct_labelmap *m)
{
    const char *stages[DCT_TABLES_MAX_STAGES];
    size_t n = t->stage_count < DCT_TABLES_MAX_STAGES ? t->stage_count : DCT_TABLES_MAX_STAGES;
    for (size_t s = 0; s < n; ++s) stages[s] = stage_row(t, 0, s)->stage;
    check_label_names(m, stages, t->stage_count, checker_fault, c);
}

typedef struct first_fault {
    char *text;
    size_t size;
    bool found;
} first_fault;

static void keep_first(void *user, const char *text)
{
    first_fault *f = user;
    if (!f->found) snprintf(f->text, f->size, "%s", text);
    f->found = true;
}

bool dct_tables_label_names_ok(const dct_labelmap *m, const char *const *stages, size_t stage_count, char *err,
                               size_t err_size)
{
    first_fault f = {err, err_size, false};
    check_label_names(m, stages, stage_count, keep_first, &f);
    return !f.found;
}

static void check_labels(checker *c, const dct_tables *t)
{
    dct_labelmap m;
    dct_tables_labels(t, &m);
    const size_t counts[DCT_LABELMAP_AXIS_COUNT] = {t->level_count, t->life_count};
    const char *what[DCT_LABELMAP_AXIS_COUNT] = {"input-torque levels", "life points"};
    for (int a = 0; a < DCT_LABELMAP_AXIS_COUNT; ++a) {
        if (m.axes[a].point_count != 0 && m.axes[a].point_count != counts[a]) {
            finding(c, SEV_ERROR, "label map %s: axis %s (%s) has %u points, the tables %zu %s, expected equal counts",
                    m.source, dct_labelmap_axis_key((dct_labelmap_axis_id)a), m.axes[a].name, m.axes[a].point_count,
                    counts[a], what[a]);
        }
    }
    check_names(c, t, &m);
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t s = 0; s < t->stage_count; ++s) {
            check_limits(c, t, &m, true, l, s);
        }
        for (size_t i = 0; i < t->life_count; ++i) {
            check_limits(c, t, &m, false, l, i);
        }
    }
}

unsigned dct_tables_run_check(const dct_tables *t, finding_fn emit, void *ctx, unsigned *warnings)
{
    assert(t != NULL);
    checker c = {emit, ctx, 0, 0};
    check_provenance(&c, t);
    if (check_levels(&c, t)) {
        check_stages(&c, t);
        bool life_clean = check_life(&c, t);
        const unsigned before_labels = c.errors;
        if (c.errors == 0) {
            check_labels(&c, t);
        }
        // Shape and cost warnings only make sense on clean rows.
        if (life_clean && c.errors == before_labels) {
            for (size_t l = 0; l < t->level_count; ++l) {
                check_curve_shape(&c, t, l, VAR_RISE_RATE);
                check_curve_shape(&c, t, l, VAR_MAX_PRESSURE);
            }
            check_costs(&c, t);
        }
    }
    if (warnings) {
        *warnings += c.warnings;
    }
    return c.errors;
}
