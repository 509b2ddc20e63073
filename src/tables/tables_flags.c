// SPDX-License-Identifier: MIT
/// The findings of one table entry (tables_flags.h): the same rules as the hygiene
/// check of dctcal/tables.h, kept per entry so that a picture can ring it and the
/// report can highlight its cell.
#include "tables/tables_flags.h"

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

typedef enum var {
    VAR_RISE_RATE,
    VAR_MAX_PRESSURE
} var;

static double value_of(const dct_tables_row *r, var v)
{
    return v == VAR_RISE_RATE ? r->rise_rate_bar_per_s : r->max_pressure_bar;
}

static void bounds_of(const dct_tables_row *r, var v, double *lo, double *hi)
{
    *lo = v == VAR_RISE_RATE ? r->bounds.rise_rate_min_bar_per_s : r->bounds.max_pressure_min_bar;
    *hi = v == VAR_RISE_RATE ? r->bounds.rise_rate_max_bar_per_s : r->bounds.max_pressure_max_bar;
}

double dct_tables_cost_ratio(const dct_tables_row *r)
{
    return r->best_cost > 0.0 ? r->cost / r->best_cost : NAN;
}

unsigned dct_tables_entry_flags(const dct_tables *t, const dct_tables_row *r)
{
    unsigned f = 0;
    static const unsigned lower[2] = {DCT_TF_RR_LOWER, DCT_TF_PM_LOWER}, upper[2] = {DCT_TF_RR_UPPER, DCT_TF_PM_UPPER};
    for (int v = VAR_RISE_RATE; v <= VAR_MAX_PRESSURE; ++v) {
        double lo, hi, x = value_of(r, (var)v);
        bounds_of(r, (var)v, &lo, &hi);
        double near = DCT_TABLES_ON_BOUND_FRACTION * (hi - lo);
        if (x - lo <= near) f |= lower[v];
        if (hi - x <= near) f |= upper[v];
    }
    double ratio = dct_tables_cost_ratio(r);
    if (ratio > DCT_TABLES_ENTRY_COST_RATIO) f |= DCT_TF_COST;
    if (!r->feasible) f |= DCT_TF_INFEASIBLE;
    // Relative slack: the reserve pressure is where the ratio equals the factor, so an
    // entry on the reserve bound may sit a rounding below it.
    if (r->capacity_ratio < t->provenance.reserve_factor * (1.0 - 1e-9)) f |= DCT_TF_RESERVE;
    return f;
}

/// True when the curve of variable v at level l turns at life row i (the step into i
/// goes the other way than the last real step before it) and turns more than
/// DCT_TABLES_MAX_REVERSALS times in all.
static bool turns_too_often_at(const dct_tables *t, size_t level, size_t i, var v)
{
    const dct_tables_row *r = t->life_rows + level * t->life_count;
    double env_lo = INFINITY, env_hi = -INFINITY;
    for (size_t k = 0; k < t->life_count; ++k) {
        double lo, hi;
        bounds_of(&r[k], v, &lo, &hi);
        env_lo = fmin(env_lo, lo);
        env_hi = fmax(env_hi, hi);
    }
    const double tie = 1e-9 * (env_hi - env_lo); // optimiser round-off is not a turn
    int last_sign = 0, turns = 0;
    bool turns_here = false;
    for (size_t k = 1; k < t->life_count; ++k) {
        double d = value_of(&r[k], v) - value_of(&r[k - 1], v);
        if (fabs(d) <= tie) continue;
        int sign = d > 0.0 ? 1 : -1;
        if (last_sign != 0 && sign != last_sign) {
            ++turns;
            turns_here = turns_here || k == i;
        }
        last_sign = sign;
    }
    return turns_here && turns > DCT_TABLES_MAX_REVERSALS;
}

/// The jump rule of docs/tables.md: a step larger than DCT_TABLES_JUMP_FRACTION of
/// max(upper bounds) - min(lower bounds) of the two rows.
static bool jumps(const dct_tables_row *a, const dct_tables_row *b, var v)
{
    double lo0, hi0, lo1, hi1;
    bounds_of(a, v, &lo0, &hi0);
    bounds_of(b, v, &lo1, &hi1);
    return fabs(value_of(b, v) - value_of(a, v)) > DCT_TABLES_JUMP_FRACTION * (fmax(hi0, hi1) - fmin(lo0, lo1));
}

unsigned dct_tables_life_flags(const dct_tables *t, size_t level, size_t i)
{
    const dct_tables_row *r = t->life_rows + level * t->life_count;
    unsigned f = dct_tables_entry_flags(t, &r[i]);
    if (i > 0) {
        if (jumps(&r[i - 1], &r[i], VAR_RISE_RATE)) f |= DCT_TF_RR_JUMP;
        if (jumps(&r[i - 1], &r[i], VAR_MAX_PRESSURE)) f |= DCT_TF_PM_JUMP;
        if (turns_too_often_at(t, level, i, VAR_RISE_RATE)) f |= DCT_TF_RR_REVERSAL;
        if (turns_too_often_at(t, level, i, VAR_MAX_PRESSURE)) f |= DCT_TF_PM_REVERSAL;
    }
    return f;
}

typedef struct text_out {
    char *s;
    size_t size, len;
} text_out;

static void say(text_out *o, const char *fmt, ...)
{
    if (o->len + 1 >= o->size) return;
    if (o->len > 0) {
        int n = snprintf(o->s + o->len, o->size - o->len, "; ");
        o->len = n < 0 ? o->size - 1 : o->len + (size_t)n;
        if (o->len >= o->size) o->len = o->size - 1;
    }
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(o->s + o->len, o->size - o->len, fmt, ap);
    va_end(ap);
    o->len = n < 0 ? o->len : o->len + (size_t)n;
    if (o->len >= o->size) o->len = o->size - 1;
}

void dct_tables_flags_text(const dct_tables *t, const dct_tables_row *r, const dct_tables_row *prev, unsigned flags,
                           char *out, size_t out_size)
{
    if (out_size == 0) return;
    out[0] = '\0';
    text_out o = {out, out_size, 0};
    const dct_tables_bounds *b = &r->bounds;
    if (flags & DCT_TF_RR_LOWER) say(&o, "rise rate on its lower search bound %.4g bar/s", b->rise_rate_min_bar_per_s);
    if (flags & DCT_TF_RR_UPPER) say(&o, "rise rate on its upper search bound %.4g bar/s", b->rise_rate_max_bar_per_s);
    if (flags & DCT_TF_PM_LOWER) {
        // The lower bound is the larger of the problem's bound and the reserve pressure.
        bool reserve = r->reserve_pressure_bar >=
                       b->max_pressure_min_bar - 1e-9 * (b->max_pressure_max_bar - b->max_pressure_min_bar);
        say(&o, "maximum pressure on its lower bound %.4g bar (%s)", b->max_pressure_min_bar,
            reserve ? "the torque-capacity reserve" : "the problem's bound");
    }
    if (flags & DCT_TF_PM_UPPER)
        say(&o, "maximum pressure on its upper search bound %.4g bar", b->max_pressure_max_bar);
    if (flags & DCT_TF_COST)
        say(&o, "cost %.4g is %.3f x the best cost found %.4g (limit %.2f x)", r->cost, dct_tables_cost_ratio(r),
            r->best_cost, DCT_TABLES_ENTRY_COST_RATIO);
    if (flags & DCT_TF_INFEASIBLE) say(&o, "infeasible: a limit is exceeded or the shift did not synchronise");
    if (flags & DCT_TF_RESERVE)
        say(&o, "capacity %.3f x the input torque, below the reserve factor %.3f", r->capacity_ratio,
            t->provenance.reserve_factor);
    if (prev && (flags & DCT_TF_RR_JUMP))
        say(&o, "rise rate jumps from %.4g bar/s at %.0f km (more than %.0f %% of its range)",
            prev->rise_rate_bar_per_s, prev->life_km, 100.0 * DCT_TABLES_JUMP_FRACTION);
    if (prev && (flags & DCT_TF_PM_JUMP))
        say(&o, "maximum pressure jumps from %.4g bar at %.0f km (more than %.0f %% of its range)",
            prev->max_pressure_bar, prev->life_km, 100.0 * DCT_TABLES_JUMP_FRACTION);
    if (flags & DCT_TF_RR_REVERSAL)
        say(&o, "the rise-rate curve changes direction here (more than %d change%s along life)",
            DCT_TABLES_MAX_REVERSALS, DCT_TABLES_MAX_REVERSALS == 1 ? "" : "s");
    if (flags & DCT_TF_PM_REVERSAL)
        say(&o, "the maximum-pressure curve changes direction here (more than %d change%s along life)",
            DCT_TABLES_MAX_REVERSALS, DCT_TABLES_MAX_REVERSALS == 1 ? "" : "s");
}

void dct_tables_msg(char *msg, size_t msg_size, const char *fmt, ...)
{
    if (!msg || msg_size == 0) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, msg_size, fmt, ap);
    va_end(ap);
}

dct_status dct_tables_view_ok(const dct_tables *t, const char *what, char *msg, size_t msg_size)
{
    if (!t || !t->levels || t->level_count == 0 || !t->life_rows || t->life_count == 0 || !t->stage_rows ||
        t->stage_count == 0) {
        dct_tables_msg(msg, msg_size, "%s: the table set has no levels, life rows or stage rows", what);
        return DCT_ERR_VALUE;
    }
    for (size_t l = 0; l < t->level_count; ++l) {
        for (size_t i = 0; i < t->life_count; ++i) {
            if (t->life_rows[l * t->life_count + i].level != l) {
                dct_tables_msg(msg, msg_size, "%s: life row %zu of level %zu has level %u, expected %zu (level-major)",
                               what, i, l, t->life_rows[l * t->life_count + i].level, l);
                return DCT_ERR_VALUE;
            }
        }
        for (size_t s = 0; s < t->stage_count; ++s) {
            if (t->stage_rows[l * t->stage_count + s].level != l) {
                dct_tables_msg(msg, msg_size, "%s: stage row %zu of level %zu has level %u, expected %zu (level-major)",
                               what, s, l, t->stage_rows[l * t->stage_count + s].level, l);
                return DCT_ERR_VALUE;
            }
        }
    }
    char report[4096];
    if (dct_tables_check(t, report, sizeof report) != DCT_OK) {
        const char *e = strstr(report, "error: ");
        const char *line = e ? e : report;
        size_t n = strcspn(line, "\n");
        dct_tables_msg(msg, msg_size, "%s: the table set fails its check: %.*s", what, (int)(n > 1000 ? 1000 : n),
                       line);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}
