// SPDX-License-Identifier: MIT
// Pass 3b of the problem loader (problem_impl.h): ranges, references and names, section
// by section, each failure one line that names the key, its value and what was expected.
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "dctcal/gear_geometry.h"
#include "problem/problem_impl.h"

/// Bounds that keep a run's time finite: every period and time constant is resolved
/// by the integrator, so tiny ones make it take steps without end.
static const double SIGNAL_MAX_FREQUENCY_HZ = 1e4;
static const double PROBLEM_MAX_DURATION_S = 10.0; ///< settle, fill, shift, post-shift times, sync time
static const double PROBLEM_MAX_END_TIME_S = 100.0;
static const double MAX_VEHICLE_SPEED_KMH = 500.0; ///< plausibility bound of every vehicle speed
static const long SOLVER_MAX_STEPS = 10000000;
static const double CALIBRATION_MAX_TIME_LIMIT_S = 604800.0; ///< a week per life point
static const double CALIBRATION_MIN_TIME_LIMIT_S = 0.01;     ///< the search needs >= 1e-3 s
static const double CALIBRATION_MAX_WEIGHT = 1e6;            ///< cost weights
static const double CALIBRATION_MIN_REFERENCE = 1e-3;        ///< cost references and limits
static const double CALIBRATION_MAX_PENALTY = 1e9;           ///< cost of a failed simulation
static const double CALIBRATION_MAX_LIFE_KM = 1e7;           ///< the life axis

typedef struct vctx {
    const char *file;
    const key_map *km;
    dct_problem_error *err;
    char base[PATH_CAP]; ///< path of the element being checked, e.g. "clutches[1]"
} vctx;

#define TRY(expr)                                                                                                      \
    do {                                                                                                               \
        dct_status try_st_ = (expr);                                                                                   \
        if (try_st_ != DCT_OK) {                                                                                       \
            return try_st_;                                                                                            \
        }                                                                                                              \
    } while (0)

DCT_PRINTF(2, 3)
static void v_base(vctx *v, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->base, sizeof v->base, fmt, ap);
    va_end(ap);
}

/// out = base + "." + field (either may be empty), cut to fit. Plain copies rather
/// than snprintf: GCC's -Wformat-truncation cannot see that schema paths are short.
static void v_path(const vctx *v, const char *field, char *out, size_t cap)
{
    size_t base_len = strlen(v->base), field_len = strlen(field), o = 0;
    const size_t room = cap - 1;
    size_t n = base_len < room ? base_len : room;
    memcpy(out, v->base, n);
    o = n;
    if (base_len > 0 && field_len > 0 && o < room) {
        out[o++] = '.';
    }
    n = field_len < room - o ? field_len : room - o;
    memcpy(out + o, field, n);
    out[o + n] = '\0';
}

static bool v_has(const vctx *v, const char *field)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    return dct_problem_key_map_find(v->km, path) != NULL;
}

/// Reports a bad value of base.field. The value shown is the file's own text when
/// the key is in the file, else `shown` (a default or derived value), else nothing.
DCT_PRINTF(5, 6)
static dct_status v_fail(const vctx *v, dct_status st, const char *field, const char *shown, const char *fmt, ...)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    const key_entry *e = dct_problem_key_map_find(v->km, path);
    const char *text = e != NULL && e->kind == NODE_SCALAR ? v->km->chars + e->text_off : shown;
    char what[700];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    unsigned line = dct_problem_key_map_line(v->km, path);
    if (text != NULL) {
        return dct_problem_set_error(v->err, st, v->file, line, "key '%s': value '%s': expected %s", path, text, what);
    }
    return dct_problem_set_error(v->err, st, v->file, line, "key '%s': expected %s", path, what);
}

static dct_status v_missing(const vctx *v, const char *field, const char *why)
{
    char path[PATH_CAP];
    v_path(v, field, path, sizeof path);
    return dct_problem_set_error(v->err, DCT_ERR_PARSE, v->file, dct_problem_key_map_line(v->km, path),
                                 "key '%s': missing required key: expected %s", path, why);
}

typedef enum bound {
    B_NONE,
    B_OPEN,
    B_CLOSED
} bound;

/// x must be finite and within the bounds; `note` (may be NULL) says where a bound comes from.
static dct_status v_range_note(const vctx *v, const char *field, double x, bound lo_kind, double lo, bound hi_kind,
                               double hi, const char *note)
{
    char shown[64];
    snprintf(shown, sizeof shown, "%.9g (default)", x);
    if (!isfinite(x)) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "a finite number");
    }
    bool lo_ok = lo_kind == B_NONE || (lo_kind == B_OPEN ? x > lo : x >= lo);
    bool hi_ok = hi_kind == B_NONE || (hi_kind == B_OPEN ? x < hi : x <= hi);
    if (lo_ok && hi_ok) {
        return DCT_OK;
    }
    const char *sep = note != NULL ? " (" : "", *end = note != NULL ? ")" : "";
    if (note == NULL) {
        note = "";
    }
    if (lo_kind != B_NONE && hi_kind != B_NONE) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "a value in %c%g, %g%c%s%s%s", lo_kind == B_OPEN ? '(' : '[', lo,
                      hi, hi_kind == B_OPEN ? ')' : ']', sep, note, end);
    }
    if (lo_kind != B_NONE) {
        return v_fail(v, DCT_ERR_VALUE, field, shown, "%s %g%s%s%s", lo_kind == B_OPEN ? ">" : ">=", lo, sep, note,
                      end);
    }
    return v_fail(v, DCT_ERR_VALUE, field, shown, "%s %g%s%s%s", hi_kind == B_OPEN ? "<" : "<=", hi, sep, note, end);
}

static dct_status v_range(const vctx *v, const char *field, double x, bound lo_kind, double lo, bound hi_kind,
                          double hi)
{
    return v_range_note(v, field, x, lo_kind, lo, hi_kind, hi, NULL);
}

static dct_status v_finite(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_NONE, 0.0, B_NONE, 0.0);
}
static dct_status v_positive(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_OPEN, 0.0, B_NONE, 0.0);
}
static dct_status v_nonneg(const vctx *v, const char *field, double x)
{
    return v_range(v, field, x, B_CLOSED, 0.0, B_NONE, 0.0);
}

/// A bound beyond the sign rule of a key: a plausibility bound, or one that keeps a run's
/// memory and time finite. Checked after the sign rule, so that message comes first. Both ends
/// are closed: a positive key with no lower bound of its own uses v_positive_upto.
static dct_status v_within(const vctx *v, const char *field, double x, double lo, double hi, const char *why)
{
    return v_range_note(v, field, x, B_CLOSED, lo, B_CLOSED, hi, why);
}

/// A positive key's bound: the sign rule's "> 0" first, then the whole interval (0, hi], so a
/// value above hi is told the lower end is open too (v_within's "[0, hi]" would offer 0).
static dct_status v_positive_upto(const vctx *v, const char *field, double x, double hi, const char *why)
{
    TRY(v_positive(v, field, x));
    return v_range_note(v, field, x, B_OPEN, 0.0, B_CLOSED, hi, why);
}

static const char PLAUSIBLE[] = "plausibility bound";
static const char RESOLVABLE[] = "bound that keeps the run's time and memory finite";
static const char COST_FINITE[] = "bound that keeps every cost and constraint finite";

/// "a, b, c" from the `name` members of an array of structs, cut to fit.
static void join_names(char *out, size_t cap, const void *array, unsigned count, size_t stride, size_t name_offset)
{
    size_t o = 0;
    out[0] = '\0';
    for (unsigned i = 0; i < count; ++i) {
        const char *name = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        size_t need = strlen(name) + 2;
        if (o + need + 5 >= cap) {
            snprintf(out + o, cap - o, "%s...", o > 0 ? ", " : "");
            return;
        }
        o += (size_t)snprintf(out + o, cap - o, "%s%s", o > 0 ? ", " : "", name);
    }
    if (count == 0) {
        snprintf(out, cap, "(none defined)");
    }
}

/// base.field must name an element of `array` (one of `kind_plural`).
static dct_status v_ref(const vctx *v, const char *field, const char *name, const void *array, unsigned count,
                        size_t stride, size_t name_offset, const char *kind_plural)
{
    if (dct_problem_name_index(array, count, stride, name_offset, name) >= 0) {
        return DCT_OK;
    }
    char names[400];
    join_names(names, sizeof names, array, count, stride, name_offset);
    return v_fail(v, DCT_ERR_REFERENCE, field, name, "the name of one of the %s: %s", kind_plural, names);
}

#define V_REF_BODY(v, p, field, wanted)                                                                                \
    v_ref(v, field, wanted, (p)->bodies, (p)->body_count, sizeof(dct_body_def), offsetof(dct_body_def, name), "bodies")

static bool name_char_ok(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

/// Names become CSV column headers, DCM/CDFX labels, store keys and plot labels, so
/// they are kept to [A-Za-z0-9_], which every one of these formats takes as it is.
static dct_status v_name(const vctx *v, const char *field, const char *name)
{
    for (const char *c = name; *c != '\0'; ++c) {
        if (!name_char_ok(*c)) {
            return v_fail(v, DCT_ERR_VALUE, field, name,
                          "a name of letters, digits and '_' only ([A-Za-z0-9_]+; it becomes part of CSV "
                          "headers and calibration labels)");
        }
    }
    return DCT_OK;
}

/// Names must be unique among the elements of one kind; seq is the sequence's full key
/// path (e.g. "frictions[0].stages"), so the message names the key from the top, with its line.
static dct_status v_unique(vctx *v, const char *seq, const void *array, unsigned count, size_t stride,
                           size_t name_offset)
{
    for (unsigned i = 1; i < count; ++i) {
        const char *ni = *(char *const *)(const void *)((const char *)array + i * stride + name_offset);
        for (unsigned j = 0; j < i; ++j) {
            const char *nj = *(char *const *)(const void *)((const char *)array + j * stride + name_offset);
            if (strcmp(ni, nj) == 0) {
                v_base(v, "%s[%u]", seq, i);
                return v_fail(v, DCT_ERR_VALUE, "name", ni, "a unique name (already used by %s[%u])", seq, j);
            }
        }
    }
    return DCT_OK;
}

static dct_status v_signal(vctx *v, const dct_signal_def *s)
{
    // v->base is the signal's path.
    TRY(v_finite(v, "amplitude", s->amplitude));
    TRY(v_nonneg(v, "frequency_hz", s->frequency_hz));
    TRY(v_within(v, "frequency_hz", s->frequency_hz, 0.0, SIGNAL_MAX_FREQUENCY_HZ, RESOLVABLE));
    TRY(v_finite(v, "phase_rad", s->phase_rad));
    TRY(v_finite(v, "offset", s->offset));
    TRY(v_finite(v, "start_time_s", s->start_time_s));
    return DCT_OK;
}

static dct_status v_bodies(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->body_count; ++i) {
        const dct_body_def *b = &p->bodies[i];
        v_base(v, "bodies[%u]", i);
        TRY(v_name(v, "name", b->name));
        TRY(v_positive(v, "inertia_kgm2", b->inertia_kgm2));
        TRY(v_within(v, "inertia_kgm2", b->inertia_kgm2, 1e-6, 1e4, PLAUSIBLE));
        TRY(v_nonneg(v, "mass_kg", b->mass_kg));
        TRY(v_within(v, "mass_kg", b->mass_kg, 0.0, 1e4, PLAUSIBLE));
        if (b->mass_kg > 0.0) {
            if (!v_has(v, "bearing_stiffness_n_per_m")) {
                return v_missing(v, "bearing_stiffness_n_per_m", "a number > 0 (required when mass_kg > 0)");
            }
            TRY(v_positive(v, "bearing_stiffness_n_per_m", b->bearing_stiffness_n_per_m));
        } else {
            TRY(v_nonneg(v, "bearing_stiffness_n_per_m", b->bearing_stiffness_n_per_m));
        }
        TRY(v_nonneg(v, "bearing_damping_ns_per_m", b->bearing_damping_ns_per_m));
        TRY(v_within(v, "initial_speed_radps", b->initial_speed_radps, -1e4, 1e4, PLAUSIBLE));
    }
    return v_unique(v, "bodies", p->bodies, p->body_count, sizeof(dct_body_def), offsetof(dct_body_def, name));
}

static dct_status v_two_bodies(vctx *v, const dct_problem *p, const char *from_key, const char *from,
                               const char *to_key, const char *to)
{
    TRY(V_REF_BODY(v, p, from_key, from));
    TRY(V_REF_BODY(v, p, to_key, to));
    if (strcmp(from, to) == 0) {
        return v_fail(v, DCT_ERR_VALUE, to_key, to, "a body other than %s '%s'", from_key, from);
    }
    return DCT_OK;
}

static dct_status v_shafts(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->shaft_count; ++i) {
        const dct_shaft_def *s = &p->shafts[i];
        v_base(v, "shafts[%u]", i);
        TRY(v_name(v, "name", s->name));
        TRY(v_two_bodies(v, p, "from", s->from, "to", s->to));
        TRY(v_positive(v, "stiffness_nm_per_rad", s->stiffness_nm_per_rad));
        TRY(v_nonneg(v, "damping_nms_per_rad", s->damping_nms_per_rad));
    }
    return v_unique(v, "shafts", p->shafts, p->shaft_count, sizeof(dct_shaft_def), offsetof(dct_shaft_def, name));
}

static dct_status v_frictions(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        const dct_friction_def *f = &p->frictions[i];
        v_base(v, "frictions[%u]", i);
        TRY(v_name(v, "name", f->name));
        TRY(v_range(v, "peak", f->peak, B_CLOSED, 1.0, B_NONE, 0.0));
        TRY(v_range(v, "mu_min", f->mu_min, B_CLOSED, 0.0, B_OPEN, 1.0));
        for (unsigned s = 0; s < f->stage_count; ++s) {
            const dct_friction_stage_def *st = &f->stages[s];
            v_base(v, "frictions[%u].stages[%u]", i, s);
            TRY(v_name(v, "name", st->name));
            TRY(v_nonneg(v, "life_start_km", st->life_start_km));
            TRY(v_range_note(v, "life_end_km", st->life_end_km, B_OPEN, st->life_start_km, B_NONE, 0.0,
                             "after life_start_km"));
            if (s > 0 && st->life_start_km < f->stages[s - 1].life_end_km) {
                return v_fail(v, DCT_ERR_VALUE, "life_start_km", NULL,
                              ">= %g, the life_end_km of stages[%u] (stages in life order, not overlapping)",
                              f->stages[s - 1].life_end_km, s - 1);
            }
            TRY(v_range(v, "mu_s", st->mu_s, B_OPEN, 0.0, B_CLOSED, 1.0));
            // The asymptote may lie below the floor mu_min (even below 0): eq. (10) then meets the
            // floor at a finite slip, as a fitted fall that is nearly linear does (docs/problem-format.md).
            TRY(v_range_note(v, "mu_k", st->mu_k, B_CLOSED, DCT_FRICTION_MU_K_LOWEST, B_CLOSED, st->mu_s,
                             "at most mu_s"));
            TRY(v_finite(v, "k_per_mps", st->k_per_mps));
            TRY(v_nonneg(v, "alpha_s_per_m", st->alpha_s_per_m));
            if (f->mu_min >= st->mu_s) {
                v_base(v, "frictions[%u]", i);
                return v_fail(v, DCT_ERR_VALUE, "mu_min", NULL, "< mu_s of stages[%u] (%g)", s, st->mu_s);
            }
        }
        char stages_path[48];
        snprintf(stages_path, sizeof stages_path, "frictions[%u].stages", i);
        TRY(v_unique(v, stages_path, f->stages, f->stage_count, sizeof(dct_friction_stage_def),
                     offsetof(dct_friction_stage_def, name)));
    }
    return v_unique(v, "frictions", p->frictions, p->friction_count, sizeof(dct_friction_def),
                    offsetof(dct_friction_def, name));
}

/// One gradient, two shapes (docs/mesh-and-friction.md): eq. (11) is the Taylor expansion of
/// eq. (10) at zero slip, so a stage's k and alpha must satisfy -alpha (mu_s - mu_k) = k. The
/// one given alone derives the other; both given must agree (to DCT_FRICTION_GRADIENT_TOLERANCE).
static dct_status v_friction_stage_gradient(vctx *v, dct_friction_law law, dct_friction_stage_def *st)
{
    const double drop = st->mu_s - st->mu_k; // >= 0 (mu_k <= mu_s is checked before)
    const bool has_k = v_has(v, "k_per_mps"), has_alpha = v_has(v, "alpha_s_per_m");
    if (has_alpha && !has_k) {
        st->k_per_mps = -st->alpha_s_per_m * drop;
        return DCT_OK;
    }
    if (!has_alpha) {
        if (drop > 0.0 && st->k_per_mps > 0.0) {
            return v_fail(v, DCT_ERR_VALUE, "k_per_mps", NULL,
                          "<= 0 when mu_k < mu_s (eq. 10 falls from mu_s to mu_k, so its gradient at zero slip, "
                          "which alpha_s_per_m is derived from, is negative)");
        }
        // Without a drop (mu_k = mu_s) eq. (10) is constant, its gradient 0 for every alpha: an
        // exponential stage would drop k. (A linear stage without mu_k is eq. 11 alone.)
        if (law == DCT_FRICTION_EXPONENTIAL && drop == 0.0 &&
            !(fabs(st->k_per_mps) <= DCT_FRICTION_GRADIENT_TOLERANCE)) {
            return v_fail(v, DCT_ERR_VALUE, "k_per_mps", NULL,
                          "0 when mu_k = mu_s under law exponential (eq. 10 is then constant, its gradient at "
                          "zero slip 0 for every alpha_s_per_m, so it cannot carry k; give mu_k < mu_s)");
        }
        st->alpha_s_per_m = drop > 0.0 ? -st->k_per_mps / drop : 0.0;
        return DCT_OK;
    }
    const double slope0 = -st->alpha_s_per_m * drop;
    if (!(fabs(slope0 - st->k_per_mps) <= DCT_FRICTION_GRADIENT_TOLERANCE)) {
        char shown[64];
        snprintf(shown, sizeof shown, "%.9g", st->alpha_s_per_m);
        return v_fail(v, DCT_ERR_VALUE, "alpha_s_per_m", shown,
                      "-alpha_s_per_m * (mu_s - mu_k) = k_per_mps to %g: inconsistent gradient at zero slip "
                      "(eq. 10 gives %.6g, eq. 11 k_per_mps = %.6g; give only k_per_mps and alpha is derived)",
                      DCT_FRICTION_GRADIENT_TOLERANCE, slope0, st->k_per_mps);
    }
    return DCT_OK;
}

static dct_status v_friction_gradients(vctx *v, dct_problem *p)
{
    for (unsigned i = 0; i < p->friction_count; ++i) {
        for (unsigned s = 0; s < p->frictions[i].stage_count; ++s) {
            v_base(v, "frictions[%u].stages[%u]", i, s);
            TRY(v_friction_stage_gradient(v, p->frictions[i].law, &p->frictions[i].stages[s]));
        }
    }
    return DCT_OK;
}

/// R' of eq. (9): the mean friction radius of an annular lining, uniform wear.
static double mean_friction_radius_m(double outer_m, double inner_m)
{
    return 2.0 * (outer_m * outer_m * outer_m - inner_m * inner_m * inner_m) /
           (3.0 * (outer_m * outer_m - inner_m * inner_m));
}

static dct_status v_clutch(vctx *v, const dct_problem *p, dct_clutch_def *c)
{
    TRY(v_name(v, "name", c->name));
    TRY(v_two_bodies(v, p, "from", c->from, "to", c->to));
    TRY(v_ref(v, "friction", c->friction, p->frictions, p->friction_count, sizeof(dct_friction_def),
              offsetof(dct_friction_def, name), "frictions"));
    TRY(v_positive(v, "lock_tolerance_radps", c->lock_tolerance_radps));
    if (c->actuation == DCT_ACTUATION_PRESSURE) {
        static const char *const required[] = {"lining_outer_radius_m", "lining_inner_radius_m", "friction_faces",
                                               "piston_outer_radius_m", "piston_inner_radius_m"};
        for (size_t k = 0; k < sizeof required / sizeof required[0]; ++k) {
            if (!v_has(v, required[k])) {
                return v_missing(v, required[k], "a value (required when actuation is pressure)");
            }
        }
        TRY(v_positive(v, "lining_inner_radius_m", c->lining_inner_radius_m));
        if (!(c->lining_inner_radius_m < c->lining_outer_radius_m)) {
            return v_fail(v, DCT_ERR_VALUE, "lining_inner_radius_m", NULL, "< lining_outer_radius_m (%g)",
                          c->lining_outer_radius_m);
        }
        // outer > inner > 0: the interval is open at 0.
        TRY(v_positive_upto(v, "lining_outer_radius_m", c->lining_outer_radius_m, 1.0, PLAUSIBLE));
        if (c->friction_faces < 1) {
            return v_fail(v, DCT_ERR_VALUE, "friction_faces", NULL, ">= 1");
        }
        if (c->friction_faces > 100) {
            return v_fail(v, DCT_ERR_VALUE, "friction_faces", NULL, "<= 100 (%s)", PLAUSIBLE);
        }
        TRY(v_nonneg(v, "piston_inner_radius_m", c->piston_inner_radius_m));
        if (!(c->piston_inner_radius_m < c->piston_outer_radius_m)) {
            return v_fail(v, DCT_ERR_VALUE, "piston_inner_radius_m", NULL, "< piston_outer_radius_m (%g)",
                          c->piston_outer_radius_m);
        }
        TRY(v_positive_upto(v, "piston_outer_radius_m", c->piston_outer_radius_m, 1.0,
                            PLAUSIBLE)); // outer > inner >= 0
        TRY(v_positive_upto(v, "max_line_pressure_bar", c->max_line_pressure_bar, 1000.0, PLAUSIBLE));
        TRY(v_range_note(v, "kiss_point_bar", c->kiss_point_bar, B_CLOSED, 0.0, B_OPEN, c->max_line_pressure_bar,
                         "below max_line_pressure_bar"));
        if (v_has(v, "torque_arm_m")) {
            TRY(v_positive(v, "torque_arm_m", c->torque_arm_m));
        } else {
            c->torque_arm_m =
                mean_friction_radius_m(c->lining_outer_radius_m, c->lining_inner_radius_m) * (double)c->friction_faces;
            if (!(isfinite(c->torque_arm_m) && c->torque_arm_m > 0.0)) {
                char shown[64];
                snprintf(shown, sizeof shown, "%.9g (computed)", c->torque_arm_m);
                return v_fail(v, DCT_ERR_VALUE, "torque_arm_m", shown, "a finite value > 0 from the geometry");
            }
        }
    } else {
        static const char *const required[] = {"torque_arm_m", "max_normal_force_n", "force_signal"};
        for (size_t k = 0; k < sizeof required / sizeof required[0]; ++k) {
            if (!v_has(v, required[k])) {
                return v_missing(v, required[k], "a value (required when actuation is force)");
            }
        }
        TRY(v_positive(v, "torque_arm_m", c->torque_arm_m));
        TRY(v_positive(v, "max_normal_force_n", c->max_normal_force_n));
        char base[PATH_CAP];
        memcpy(base, v->base, sizeof base);
        v_base(v, "%s.force_signal", base);
        TRY(v_signal(v, &c->force_signal));
        memcpy(v->base, base, sizeof base);
    }
    return DCT_OK;
}

static dct_status v_clutches(vctx *v, dct_problem *p)
{
    if (p->clutch_count > PROBLEM_MAX_CLUTCHES) { // the schema caps it already; a second guard
        v->base[0] = '\0';
        return v_fail(v, DCT_ERR_VALUE, "clutches", NULL, "at most %d clutches", PROBLEM_MAX_CLUTCHES);
    }
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        v_base(v, "clutches[%u]", i);
        TRY(v_clutch(v, p, &p->clutches[i]));
    }
    return v_unique(v, "clutches", p->clutches, p->clutch_count, sizeof(dct_clutch_def),
                    offsetof(dct_clutch_def, name));
}

static dct_status v_meshes(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        const dct_mesh_def *m = &p->meshes[i];
        v_base(v, "meshes[%u]", i);
        TRY(v_name(v, "name", m->name));
        TRY(v_two_bodies(v, p, "driver", m->driver, "driven", m->driven));
        if (m->driver_teeth < 5) {
            return v_fail(v, DCT_ERR_VALUE, "driver_teeth", NULL, ">= 5 teeth");
        }
        if (m->driven_teeth < 5) {
            return v_fail(v, DCT_ERR_VALUE, "driven_teeth", NULL, ">= 5 teeth");
        }
        if (m->driver_teeth > MESH_MAX_TEETH || m->driven_teeth > MESH_MAX_TEETH) {
            return v_fail(v, DCT_ERR_VALUE, m->driver_teeth > MESH_MAX_TEETH ? "driver_teeth" : "driven_teeth", NULL,
                          "<= %d teeth (%s)", MESH_MAX_TEETH, PLAUSIBLE);
        }
        TRY(v_positive_upto(v, "normal_module_mm", m->normal_module_mm, 100.0, PLAUSIBLE));
        TRY(v_range(v, "pressure_angle_deg", m->pressure_angle_deg, B_OPEN, 10.0, B_OPEN, 30.0));
        if (m->contact_ratio != 0.0) {
            if (!(m->contact_ratio > 1.0 && m->contact_ratio < 2.0)) {
                return v_fail(v, DCT_ERR_VALUE, "contact_ratio", NULL,
                              "0 (computed from the involute geometry) or a value in (1, 2)");
            }
        } else {
            // The model needs 1 < eps < 2 (one or two pairs in contact): check the computed one now.
            double eps =
                dct_mesh_contact_ratio(m->driver_teeth, m->driven_teeth, m->normal_module_mm, m->pressure_angle_deg);
            if (!(eps > 1.0 && eps < 2.0)) {
                char shown[64];
                snprintf(shown, sizeof shown, "%.4g (computed)", eps);
                return v_fail(v, DCT_ERR_VALUE, "contact_ratio", shown,
                              "a contact ratio in (1, 2) from the teeth, normal_module_mm and pressure_angle_deg "
                              "(or give contact_ratio)");
            }
        }
        TRY(v_positive(v, "single_pair_stiffness_n_per_m", m->single_pair_stiffness_n_per_m));
        TRY(v_range_note(v, "double_pair_stiffness_n_per_m", m->double_pair_stiffness_n_per_m, B_CLOSED,
                         m->single_pair_stiffness_n_per_m, B_NONE, 0.0, "at least single_pair_stiffness_n_per_m"));
        TRY(v_range(v, "damping_ratio", m->damping_ratio, B_CLOSED, 0.0, B_OPEN, 1.0));
        TRY(v_finite(v, "line_of_action_angle_deg", m->line_of_action_angle_deg));
        if (m->harmonics < 1 || m->harmonics > PROBLEM_MAX_HARMONICS) {
            char shown[32];
            snprintf(shown, sizeof shown, "%u", m->harmonics);
            return v_fail(v, DCT_ERR_VALUE, "harmonics", shown, "a value in [1, %d]", PROBLEM_MAX_HARMONICS);
        }
        if (m->te_phase_count != m->te_amplitude_count) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", m->te_phase_count);
            return v_fail(v, DCT_ERR_VALUE, "te_phase_rad", shown, "as many values as te_amplitude_m (%u)",
                          m->te_amplitude_count);
        }
        if (m->te_amplitude_count > m->harmonics) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", m->te_amplitude_count);
            return v_fail(v, DCT_ERR_VALUE, "te_amplitude_m", shown, "at most harmonics (%u) values", m->harmonics);
        }
        for (unsigned k = 0; k < m->te_amplitude_count; ++k) {
            char field[48];
            snprintf(field, sizeof field, "te_amplitude_m[%u]", k);
            TRY(v_nonneg(v, field, m->te_amplitude_m[k]));
            snprintf(field, sizeof field, "te_phase_rad[%u]", k);
            TRY(v_finite(v, field, m->te_phase_rad[k]));
        }
    }
    return v_unique(v, "meshes", p->meshes, p->mesh_count, sizeof(dct_mesh_def), offsetof(dct_mesh_def, name));
}

/// values[] strictly increasing (or non-decreasing), each within [lo, hi].
static dct_status v_axis(const vctx *v, const char *key, const double *values, unsigned count, bool strict,
                         bound lo_kind, double lo, bound hi_kind, double hi)
{
    for (unsigned k = 0; k < count; ++k) {
        char field[96];
        snprintf(field, sizeof field, "%s[%u]", key, k);
        TRY(v_range(v, field, values[k], lo_kind, lo, hi_kind, hi));
        if (k > 0 && (strict ? !(values[k] > values[k - 1]) : !(values[k] >= values[k - 1]))) {
            return v_fail(v, DCT_ERR_VALUE, field, NULL, "%s %g, the value of %s[%u] (%s)",
                          strict ? ">" : ">=", values[k - 1], key, k - 1,
                          strict ? "strictly increasing" : "non-decreasing");
        }
    }
    return DCT_OK;
}

static dct_status v_engine(vctx *v, const dct_problem *p)
{
    const dct_engine_def *e = p->engine;
    if (e == NULL) {
        return DCT_OK;
    }
    v_base(v, "engine");
    TRY(V_REF_BODY(v, p, "body", e->body));
    TRY(v_axis(v, "speed_axis_rpm", e->speed_axis_rpm, e->speed_axis_count, true, B_CLOSED, 0.0, B_NONE, 0.0));
    for (unsigned r = 0; r < e->map_count; ++r) {
        const dct_engine_map_row *row = &e->map[r];
        v_base(v, "engine.map[%u]", r);
        TRY(v_range(v, "throttle", row->throttle, B_CLOSED, 0.0, B_CLOSED, 1.0));
        if (r > 0 && !(row->throttle > e->map[r - 1].throttle)) {
            return v_fail(v, DCT_ERR_VALUE, "throttle", NULL,
                          "> %g, the throttle of map[%u] (rows strictly increasing in throttle)",
                          e->map[r - 1].throttle, r - 1);
        }
        if (row->torque_count != e->speed_axis_count) {
            char shown[48];
            snprintf(shown, sizeof shown, "%u values", row->torque_count);
            return v_fail(v, DCT_ERR_VALUE, "torque_nm", shown, "%u values, one per speed_axis_rpm point",
                          e->speed_axis_count);
        }
        for (unsigned k = 0; k < row->torque_count; ++k) {
            char field[48];
            snprintf(field, sizeof field, "torque_nm[%u]", k);
            TRY(v_finite(v, field, row->torque_nm[k]));
        }
    }
    v_base(v, "engine");
    TRY(v_positive(v, "torque_time_constant_s", e->torque_time_constant_s));
    TRY(v_within(v, "torque_time_constant_s", e->torque_time_constant_s, 1e-5, 10.0, RESOLVABLE));
    const dct_intervention_def *iv = &e->intervention;
    v_base(v, "engine.intervention");
    TRY(v_nonneg(v, "kp_nm_per_radps", iv->kp_nm_per_radps));
    TRY(v_nonneg(v, "ki_nm_per_rad", iv->ki_nm_per_rad));
    TRY(v_nonneg(v, "kd_nms2_per_rad", iv->kd_nms2_per_rad));
    TRY(v_nonneg(v, "max_reduction_nm", iv->max_reduction_nm));
    if (iv->enabled) {
        if (!v_has(v, "max_reduction_nm")) {
            return v_missing(v, "max_reduction_nm", "a number >= 0 (required when the intervention is enabled)");
        }
        if (!v_has(v, "sync_time_s")) {
            return v_missing(v, "sync_time_s", "a number > 0 (required when the intervention is enabled)");
        }
    }
    if (iv->enabled || v_has(v, "sync_time_s")) {
        TRY(v_positive_upto(v, "sync_time_s", iv->sync_time_s, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    }
    return DCT_OK;
}

static dct_status v_torque_sources(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->torque_source_count; ++i) {
        const dct_torque_source_def *t = &p->torque_sources[i];
        v_base(v, "torque_sources[%u]", i);
        TRY(v_name(v, "name", t->name));
        TRY(V_REF_BODY(v, p, "body", t->body));
        v_base(v, "torque_sources[%u].signal", i);
        TRY(v_signal(v, &t->signal));
    }
    return v_unique(v, "torque_sources", p->torque_sources, p->torque_source_count, sizeof(dct_torque_source_def),
                    offsetof(dct_torque_source_def, name));
}

static dct_status v_vehicle(vctx *v, const dct_problem *p)
{
    const dct_vehicle_def *w = p->vehicle;
    if (w == NULL) {
        return DCT_OK;
    }
    v_base(v, "vehicle");
    TRY(V_REF_BODY(v, p, "body", w->body));
    TRY(v_positive_upto(v, "mass_kg", w->mass_kg, 1e5, PLAUSIBLE));
    TRY(v_positive_upto(v, "wheel_radius_m", w->wheel_radius_m, 2.0, PLAUSIBLE));
    TRY(v_nonneg(v, "drag_coefficient", w->drag_coefficient));
    TRY(v_nonneg(v, "frontal_area_m2", w->frontal_area_m2));
    TRY(v_nonneg(v, "air_density_kg_m3", w->air_density_kg_m3));
    TRY(v_nonneg(v, "rolling_resistance_coefficient", w->rolling_resistance_coefficient));
    TRY(v_range(v, "road_grade_rad", w->road_grade_rad, B_OPEN, -0.5, B_OPEN, 0.5));
    TRY(v_positive_upto(v, "gravity_m_s2", w->gravity_m_s2, 100.0, PLAUSIBLE));
    return DCT_OK;
}

/// min < max, nominal and the three levels within [min, max], levels non-decreasing.
static dct_status v_control_range(vctx *v, const dct_control_range *r)
{
    TRY(v_finite(v, "min", r->min));
    TRY(v_range_note(v, "max", r->max, B_OPEN, r->min, B_NONE, 0.0, "above min"));
    TRY(v_range_note(v, "nominal", r->nominal, B_CLOSED, r->min, B_CLOSED, r->max, "within [min, max]"));
    if (r->level_count != 3) {
        return v_fail(v, DCT_ERR_VALUE, "levels", NULL, "3 levels");
    }
    return v_axis(v, "levels", r->levels, r->level_count, false, B_CLOSED, r->min, B_CLOSED, r->max);
}

static dct_status v_shift(vctx *v, const dct_problem *p)
{
    const dct_shift_def *s = p->shift;
    if (s == NULL) {
        return DCT_OK;
    }
    v_base(v, "shift");
    TRY(v_name(v, "from_gear", s->from_gear));
    TRY(v_name(v, "to_gear", s->to_gear));
    static const size_t stride = sizeof(dct_clutch_def), off = offsetof(dct_clutch_def, name);
    TRY(v_ref(v, "off_going_clutch", s->off_going_clutch, p->clutches, p->clutch_count, stride, off, "clutches"));
    TRY(v_ref(v, "on_coming_clutch", s->on_coming_clutch, p->clutches, p->clutch_count, stride, off, "clutches"));
    if (strcmp(s->off_going_clutch, s->on_coming_clutch) == 0) {
        return v_fail(v, DCT_ERR_VALUE, "on_coming_clutch", s->on_coming_clutch,
                      "a clutch other than the off_going_clutch");
    }
    const dct_clutch_def *off_going =
        &p->clutches[NAME_INDEX(p->clutches, p->clutch_count, dct_clutch_def, s->off_going_clutch)];
    const dct_clutch_def *on_coming =
        &p->clutches[NAME_INDEX(p->clutches, p->clutch_count, dct_clutch_def, s->on_coming_clutch)];
    if (off_going->actuation != DCT_ACTUATION_PRESSURE) {
        return v_fail(v, DCT_ERR_VALUE, "off_going_clutch", s->off_going_clutch,
                      "a clutch with actuation: pressure (the shift controller commands pressures)");
    }
    if (on_coming->actuation != DCT_ACTUATION_PRESSURE) {
        return v_fail(v, DCT_ERR_VALUE, "on_coming_clutch", s->on_coming_clutch,
                      "a clutch with actuation: pressure (the shift controller commands pressures)");
    }
    if (s->schedule_speed_count != s->schedule_throttle_count) {
        char shown[48];
        snprintf(shown, sizeof shown, "%u values", s->schedule_speed_count);
        return v_fail(v, DCT_ERR_VALUE, "schedule_speed_kmh", shown, "as many values as schedule_throttle (%u)",
                      s->schedule_throttle_count);
    }
    TRY(v_axis(v, "schedule_throttle", s->schedule_throttle, s->schedule_throttle_count, true, B_CLOSED, 0.0, B_CLOSED,
               1.0));
    // An upshift at standstill never comes: the command fires when the speed rises through it.
    TRY(v_axis(v, "schedule_speed_kmh", s->schedule_speed_kmh, s->schedule_speed_count, false, B_OPEN, 0.0, B_CLOSED,
               MAX_VEHICLE_SPEED_KMH));
    TRY(v_range(v, "throttle", s->throttle, B_CLOSED, 0.0, B_CLOSED, 1.0));
    TRY(v_range_note(v, "holding_pressure_bar", s->holding_pressure_bar, B_OPEN, off_going->kiss_point_bar, B_CLOSED,
                     off_going->max_line_pressure_bar,
                     "above the off-going kiss_point_bar, at most its max_line_pressure_bar"));
    // Above 10 it is no step: a margin that large holds many times the torque, and the capacity
    // it asks of the coordinated law makes the run stiff without end (1e8 never finished).
    TRY(v_range(v, "off_going_step_margin", s->off_going_step_margin, B_CLOSED, 1.0, B_CLOSED, 10.0));
    TRY(v_positive(v, "off_going_release_rate_bar_per_s", s->off_going_release_rate_bar_per_s));
    TRY(v_range_note(v, "fill_pressure_bar", s->fill_pressure_bar, B_OPEN, 0.0, B_CLOSED,
                     on_coming->max_line_pressure_bar, "at most the on-coming max_line_pressure_bar"));
    TRY(v_positive_upto(v, "fill_time_s", s->fill_time_s, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_nonneg(v, "settle_time_s", s->settle_time_s));
    TRY(v_within(v, "settle_time_s", s->settle_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_nonneg(v, "post_shift_time_s", s->post_shift_time_s));
    TRY(v_within(v, "post_shift_time_s", s->post_shift_time_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    TRY(v_positive_upto(v, "max_shift_time_s", s->max_shift_time_s, PROBLEM_MAX_DURATION_S, RESOLVABLE));

    v_base(v, "shift.rise_rate_bar_per_s");
    TRY(v_positive(v, "min", s->rise_rate_bar_per_s.min));
    TRY(v_control_range(v, &s->rise_rate_bar_per_s));

    v_base(v, "shift.max_pressure_bar");
    const dct_control_range *mp = &s->max_pressure_bar;
    TRY(v_range_note(v, "min", mp->min, B_OPEN, on_coming->kiss_point_bar, B_NONE, 0.0,
                     "above the on-coming kiss_point_bar"));
    TRY(v_control_range(v, mp));
    if (mp->max > on_coming->max_line_pressure_bar) {
        return v_fail(v, DCT_ERR_VALUE, "max", NULL, "<= %g, the max_line_pressure_bar of on-coming clutch '%s'",
                      on_coming->max_line_pressure_bar, on_coming->name);
    }
    return DCT_OK;
}

/// Longest simulated time of a run: the shift's settle time (4x, the longest pre-shift run
/// the schedule start allows), its give-up time and the post-shift window after the latest
/// synchronisation (the simulator runs all of it, src/sim.c); solver.end_time_s without a shift.
static double simulated_time_s(const dct_problem *p)
{
    return p->shift != NULL ? dct_problem_longest_run_s(p) : p->solver.end_time_s;
}

/// The coordinated mode's keys (docs/problem-format.md): each bound keeps the loop a loop
/// (crossover below the slipping shuffle mode, filter faster than the loop, target inside the band).
static dct_status v_shift_control(vctx *v, const dct_problem *p)
{
    const dct_shift_def *s = p->shift;
    if (s == NULL) {
        return DCT_OK;
    }
    v_base(v, "shift");
    TRY(v_range(v, "tie_up_margin", s->tie_up_margin, B_OPEN, 0.0, B_CLOSED, 1.0));
    v_base(v, "shift.slip_control");
    const dct_slip_control_def *sc = &s->slip_control;
    // A loop slower than 1/(0.1 rad/s) = 10 s, the longest give-up time max_shift_time_s allows,
    // cannot act within any shift; its anti-windup divides by K_i T_t = K_p / 2, which is prop. to w_c.
    TRY(v_range_note(v, "crossover_radps", sc->crossover_radps, B_CLOSED, 0.1, B_CLOSED, 100.0,
                     "1 / crossover_radps at most 10 s, the longest shift.max_shift_time_s"));
    TRY(v_range_note(v, "accel_filter_s", sc->accel_filter_s, B_OPEN, 0.0, B_OPEN, 1.0 / sc->crossover_radps,
                     "faster than the loop: below 1 / crossover_radps"));
    TRY(v_range(v, "band_rpm", sc->band_rpm, B_OPEN, 0.0, B_CLOSED, 1000.0));
    TRY(v_range_note(v, "target_rpm", sc->target_rpm, B_OPEN, 0.0, B_OPEN, sc->band_rpm, "inside (0, band_rpm)"));
    TRY(v_range(v, "approach_time_s", sc->approach_time_s, B_OPEN, 0.0, B_CLOSED, 1.0));
    return DCT_OK;
}

static dct_status v_initial(vctx *v, const dct_problem *p)
{
    v_base(v, "initial");
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && (p->shift == NULL || p->vehicle == NULL)) {
        return v_fail(v, DCT_ERR_VALUE, "mode", "from_schedule",
                      "explicit (from_schedule needs both a shift and a vehicle section)");
    }
    TRY(v_nonneg(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh));
    TRY(v_within(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh, 0.0, MAX_VEHICLE_SPEED_KMH, PLAUSIBLE));
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && p->initial.vehicle_speed_kmh == 0.0 &&
        p->shift->settle_time_s == 0.0) {
        // The derived start is the upshift speed itself, and the command fires only when
        // the speed rises through it.
        v_base(v, "shift");
        return v_fail(v, DCT_ERR_VALUE, "settle_time_s", "0 (default)",
                      "> 0 with initial.mode from_schedule (the run would start at the upshift speed, "
                      "and the shift command fires only when the speed rises through it)");
    }
    if (p->initial.mode == DCT_INITIAL_FROM_SCHEDULE && p->initial.vehicle_speed_kmh > 0.0) {
        // The shift command fires when the speed rises through the upshift speed.
        double upshift = dct_problem_upshift_speed_kmh(p);
        TRY(v_range_note(v, "vehicle_speed_kmh", p->initial.vehicle_speed_kmh, B_CLOSED, 0.0, B_OPEN, upshift,
                         "below the upshift speed of shift.schedule_speed_kmh at shift.throttle"));
    }
    return DCT_OK;
}

static dct_status v_solver(vctx *v, const dct_problem *p)
{
    const dct_solver_def *s = &p->solver;
    v_base(v, "solver");
    // Lower bounds on tolerances and time scales bound the number of integrator steps.
    TRY(v_range(v, "rtol", s->rtol, B_OPEN, 0.0, B_CLOSED, 1e-2));
    TRY(v_within(v, "rtol", s->rtol, 1e-12, 1e-2, RESOLVABLE));
    TRY(v_positive(v, "atol_angle_rad", s->atol_angle_rad));
    TRY(v_within(v, "atol_angle_rad", s->atol_angle_rad, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "atol_speed_radps", s->atol_speed_radps));
    TRY(v_within(v, "atol_speed_radps", s->atol_speed_radps, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "atol_displacement_m", s->atol_displacement_m));
    TRY(v_within(v, "atol_displacement_m", s->atol_displacement_m, 1e-15, 1.0, RESOLVABLE));
    TRY(v_positive(v, "output_interval_s", s->output_interval_s));
    TRY(v_within(v, "output_interval_s", s->output_interval_s, 1e-6, 1.0, RESOLVABLE));
    TRY(v_positive_upto(v, "end_time_s", s->end_time_s, PROBLEM_MAX_END_TIME_S, RESOLVABLE));
    if (s->max_steps <= 0) {
        return v_fail(v, DCT_ERR_VALUE, "max_steps", NULL, "> 0");
    }
    if (s->max_steps > SOLVER_MAX_STEPS) {
        return v_fail(v, DCT_ERR_VALUE, "max_steps", NULL, "<= %ld (%s)", SOLVER_MAX_STEPS, RESOLVABLE);
    }
    TRY(v_range(v, "full_tolerance_factor", s->full_tolerance_factor, B_CLOSED, 0.01, B_CLOSED, 100.0));
    if (s->rtol * s->full_tolerance_factor > 1e-2) {
        return v_fail(v, DCT_ERR_VALUE, "full_tolerance_factor", NULL,
                      "<= %g: rtol x full_tolerance_factor is full fidelity's relative tolerance, at most 1e-2",
                      1e-2 / s->rtol);
    }
    if (s->rtol * s->full_tolerance_factor < 1e-12) {
        return v_fail(v, DCT_ERR_VALUE, "full_tolerance_factor", NULL,
                      ">= %g: rtol x full_tolerance_factor is full fidelity's relative tolerance, at least 1e-12 (%s)",
                      1e-12 / s->rtol, RESOLVABLE);
    }
    TRY(v_positive(v, "lock_stabilisation_s", s->lock_stabilisation_s));
    TRY(v_within(v, "lock_stabilisation_s", s->lock_stabilisation_s, 1e-6, 1.0, RESOLVABLE));
    if (s->max_order > 12 ||
        ((s->integrator_full == DCT_INTEGRATOR_BDF || s->integrator_fast == DCT_INTEGRATOR_BDF) && s->max_order > 5)) {
        return v_fail(v, DCT_ERR_VALUE, "max_order", NULL, "0 (default) or 1..12 for Adams, 1..5 when BDF is used");
    }
    // The trace keeps one row per output interval of the simulated time.
    double rows = simulated_time_s(p) / s->output_interval_s;
    if (rows > (double)DCT_PROBLEM_MAX_TRACE_ROWS) {
        return v_fail(v, DCT_ERR_VALUE, "output_interval_s", NULL,
                      ">= %g s: %s %g s of simulated time would give %.3g trace rows, at most %d are kept",
                      simulated_time_s(p) / (double)DCT_PROBLEM_MAX_TRACE_ROWS,
                      p->shift != NULL
                          ? "4 x shift.settle_time_s + shift.max_shift_time_s + max(shift.post_shift_time_s, "
                            "metrics.shuffle_window_s) ="
                          : "end_time_s =",
                      simulated_time_s(p), rows, DCT_PROBLEM_MAX_TRACE_ROWS);
    }
    return DCT_OK;
}

static dct_status v_metrics(vctx *v, const dct_problem *p)
{
    const dct_metrics_def *m = &p->metrics;
    v_base(v, "metrics");
    TRY(v_nonneg(v, "stick_slip_hysteresis_radps", m->stick_slip_hysteresis_radps));
    TRY(v_positive(v, "sensor_sample_hz", m->sensor_sample_hz));
    TRY(v_within(v, "sensor_sample_hz", m->sensor_sample_hz, 1.0, 1e5, RESOLVABLE));
    TRY(v_range_note(v, "sensor_cutoff_hz", m->sensor_cutoff_hz, B_OPEN, 0.0, B_OPEN, 0.5 * m->sensor_sample_hz,
                     "below half of sensor_sample_hz"));
    TRY(v_positive(v, "engagements_per_km", m->engagements_per_km));
    // --life-engagements N is divided by it.
    TRY(v_within(v, "engagements_per_km", m->engagements_per_km, 1e-3, 1e3, PLAUSIBLE));
    return DCT_OK;
}

/// The synchronisation rule and the filters of the phenomenon metrics (docs/metrics.md).
/// The corners must lie below the trace's Nyquist frequency, or the filter is undefined.
static dct_status v_sync_metrics(vctx *v, const dct_problem *p)
{
    if (p->shift != NULL) {
        const dct_shift_def *s = p->shift;
        v_base(v, "shift");
        TRY(v_positive_upto(v, "sync_band_rpm", s->sync_band_rpm, 1000.0, PLAUSIBLE));
        // A dwell as long as the give-up time is allowed: no run then synchronises (a result).
        TRY(v_nonneg(v, "sync_dwell_s", s->sync_dwell_s));
        TRY(v_within(v, "sync_dwell_s", s->sync_dwell_s, 0.0, PROBLEM_MAX_DURATION_S, RESOLVABLE));
    }
    const dct_metrics_def *m = &p->metrics;
    double nyquist = 0.5 / p->solver.output_interval_s;
    char note[160];
    snprintf(note, sizeof note, "below %g Hz, half the trace rate 1/solver.output_interval_s", nyquist);
    v_base(v, "metrics");
    TRY(v_range_note(v, "self_excitation_highpass_hz", m->self_excitation_highpass_hz, B_OPEN, 0.0, B_OPEN, nyquist,
                     note));
    TRY(v_range_note(v, "self_excitation_window_s", m->self_excitation_window_s, B_CLOSED,
                     2.0 * p->solver.output_interval_s, B_CLOSED, PROBLEM_MAX_DURATION_S,
                     "at least two trace samples, at most 10 s"));
    if (m->shuffle_band_count != 2) { // the schema asks for exactly 2; a second guard
        return v_fail(v, DCT_ERR_VALUE, "shuffle_band_hz", NULL, "exactly 2 entries [low, high]");
    }
    TRY(v_range_note(v, "shuffle_band_hz[0]", m->shuffle_band_hz[0], B_OPEN, 0.0, B_OPEN, m->shuffle_band_hz[1],
                     "the low corner: above 0, below the high corner"));
    TRY(v_range_note(v, "shuffle_band_hz[1]", m->shuffle_band_hz[1], B_OPEN, m->shuffle_band_hz[0], B_OPEN, nyquist,
                     note));
    TRY(v_range_note(v, "shuffle_window_s", m->shuffle_window_s, B_CLOSED, 2.0 * p->solver.output_interval_s, B_CLOSED,
                     PROBLEM_MAX_DURATION_S, "at least two trace samples, at most 10 s"));
    TRY(v_range_note(v, "mesh_average_window_s", m->mesh_average_window_s, B_CLOSED, 2.0 * p->solver.output_interval_s,
                     B_CLOSED, 10.0, "at least two trace samples, at most 10 s"));
    return DCT_OK;
}

/// One contradiction of the sync band and a slip_control key, named on the key the file gives.
static dct_status sync_band_refused(vctx *v, bool sync_given, const char *sync_op, const char *slip_key,
                                    double slip_value, const char *slip_op, double sync, const char *why)
{
    if (sync_given) {
        v_base(v, "shift");
        return v_fail(v, DCT_ERR_VALUE, "sync_band_rpm", NULL, "%s %g, shift.slip_control.%s (%s)", sync_op, slip_value,
                      slip_key, why);
    }
    v_base(v, "shift.slip_control");
    return v_fail(v, DCT_ERR_VALUE, slip_key, NULL, "%s %g, shift.sync_band_rpm (%s)", slip_op, sync, why);
}

/// The synchronisation band must hold the band the slip controller keeps the slip in, or a run
/// the controller holds at its target is judged unsynchronised. The message names
/// shift.sync_band_rpm when the file gives it (the metric's rule is what contradicts the
/// controller), else the slip_control key the file gives (the defaults agree, so one is given).
static dct_status v_sync_band_holds_slip_band(vctx *v, const dct_shift_def *s)
{
    const dct_slip_control_def *sc = &s->slip_control;
    const double sync = s->sync_band_rpm;
    const bool sync_given = dct_problem_key_map_find(v->km, "shift.sync_band_rpm") != NULL;
    static const char HELD[] = "the slip controller holds the slip at slip_control.target_rpm in [0, "
                               "slip_control.band_rpm]; a narrower synchronisation band judges every run it holds "
                               "unsynchronised";
    if (!(sync > sc->target_rpm)) {
        return sync_band_refused(v, sync_given, ">", "target_rpm", sc->target_rpm, "<", sync, HELD);
    }
    if (!(sync >= sc->band_rpm)) {
        return sync_band_refused(v, sync_given, ">=", "band_rpm", sc->band_rpm, "<=", sync, HELD);
    }
    return DCT_OK;
}

/// Keys each in range alone that contradict another section (docs/problem-format.md,
/// "Cross-key bounds"): checked after solver and metrics, whose values they use.
static dct_status v_shift_cross_keys(vctx *v, const dct_problem *p)
{
    const dct_shift_def *s = p->shift;
    if (s == NULL) {
        return DCT_OK;
    }
    const dct_slip_control_def *sc = &s->slip_control;
    const double two_samples_s = 2.0 * p->solver.output_interval_s;
    v_base(v, "shift.slip_control");
    // A time constant under two trace samples is no TCU filter or reference the trace can show,
    // and as 1/tau grows the filter's eigenvalue stalls the integrator (mxstep) and the
    // reference's rate -(s_e - s*)/tau at the engagement grows without bound.
    TRY(v_range_note(v, "accel_filter_s", sc->accel_filter_s, B_CLOSED, two_samples_s, B_OPEN,
                     1.0 / sc->crossover_radps,
                     "at least two trace samples, 2 x solver.output_interval_s; below 1 / crossover_radps"));
    TRY(v_range_note(v, "approach_time_s", sc->approach_time_s, B_CLOSED, two_samples_s, B_CLOSED, 1.0,
                     "at least two trace samples, 2 x solver.output_interval_s"));
    return v_sync_band_holds_slip_band(v, s);
}

/// The four references of the cost (the section's or a torque level's), under `base`.
static dct_status v_reference(vctx *v, const char *base, const dct_calibration_reference *r)
{
    v_base(v, "%s.reference", base);
    TRY(v_positive(v, "hub_speed_std_rpm", r->hub_speed_std_rpm));
    TRY(v_within(v, "hub_speed_std_rpm", r->hub_speed_std_rpm, CALIBRATION_MIN_REFERENCE, 1e4, COST_FINITE));
    TRY(v_positive(v, "stick_slip_count", r->stick_slip_count));
    TRY(v_within(v, "stick_slip_count", r->stick_slip_count, CALIBRATION_MIN_REFERENCE, 1e4, COST_FINITE));
    TRY(v_positive(v, "friction_loss_J", r->friction_loss_J));
    TRY(v_within(v, "friction_loss_J", r->friction_loss_J, CALIBRATION_MIN_REFERENCE, 1e9, COST_FINITE));
    TRY(v_positive(v, "shift_time_s", r->shift_time_s));
    TRY(v_within(v, "shift_time_s", r->shift_time_s, CALIBRATION_MIN_REFERENCE, PROBLEM_MAX_DURATION_S, COST_FINITE));
    return DCT_OK;
}

/// The two limits (the section's or a torque level's), under `base`.
static dct_status v_limits(vctx *v, const char *base, const dct_calibration_limits *l, const dct_problem *p)
{
    v_base(v, "%s.limits", base);
    // The limits also scale the constraints (g / limit): a tiny one would make them infinite.
    TRY(v_positive(v, "max_friction_loss_J", l->max_friction_loss_J));
    TRY(v_within(v, "max_friction_loss_J", l->max_friction_loss_J, CALIBRATION_MIN_REFERENCE, 1e9, COST_FINITE));
    if (p->shift != NULL) {
        // A limit above the simulator's give-up time could never be tested.
        TRY(v_range_note(v, "max_shift_time_s", l->max_shift_time_s, B_OPEN, 0.0, B_CLOSED, p->shift->max_shift_time_s,
                         "at most shift.max_shift_time_s"));
    } else {
        TRY(v_positive(v, "max_shift_time_s", l->max_shift_time_s));
    }
    TRY(v_within(v, "max_shift_time_s", l->max_shift_time_s, CALIBRATION_MIN_REFERENCE, PROBLEM_MAX_DURATION_S,
                 COST_FINITE));
    return DCT_OK;
}

/// The cost terms beyond the paper's four: weights >= 0, references > 0.
static dct_status v_calibration_extra(vctx *v, const dct_problem *p)
{
    const dct_calibration_def *c = &p->calibration;
    v_base(v, "calibration.weights");
    TRY(v_nonneg(v, "self_excitation", c->weights.self_excitation));
    TRY(v_within(v, "self_excitation", c->weights.self_excitation, 0.0, CALIBRATION_MAX_WEIGHT, COST_FINITE));
    TRY(v_nonneg(v, "shuffle", c->weights.shuffle));
    TRY(v_within(v, "shuffle", c->weights.shuffle, 0.0, CALIBRATION_MAX_WEIGHT, COST_FINITE));
    v_base(v, "calibration.reference");
    TRY(v_positive(v, "self_excitation_rpm", c->reference.self_excitation_rpm));
    TRY(v_within(v, "self_excitation_rpm", c->reference.self_excitation_rpm, CALIBRATION_MIN_REFERENCE, 1e4,
                 COST_FINITE));
    TRY(v_positive(v, "shuffle_rpm", c->reference.shuffle_rpm));
    TRY(v_within(v, "shuffle_rpm", c->reference.shuffle_rpm, CALIBRATION_MIN_REFERENCE, 1e4, COST_FINITE));
    v_base(v, "calibration");
    TRY(v_range_note(v, "torque_reserve_factor", c->torque_reserve_factor, B_CLOSED, 1.0, B_CLOSED, 10.0,
                     "from 1 (the capacity just holds the input torque) to 10"));
    TRY(v_range_note(v, "smoothing_weight", c->smoothing_weight, B_CLOSED, 0.0, B_CLOSED, 100.0,
                     "from 0 (no penalty on changes between life points) to 100"));
    if (!isnan(c->cost_noise_rel)) { // NAN: not given, the fidelity's own
        TRY(v_range_note(v, "cost_noise_rel", c->cost_noise_rel, B_CLOSED, 0.0, B_CLOSED, 0.1,
                         "from 0 (every gain counts) to 0.1"));
    }
    return DCT_OK;
}

/// Torque levels: torques strictly increasing within what an engine delivers; each level's
/// references and limits as the section's (docs/problem-format.md#calibration).
static dct_status v_calibration_levels(vctx *v, const dct_problem *p)
{
    const dct_calibration_def *c = &p->calibration;
    for (unsigned i = 0; i < c->torque_level_count; ++i) {
        const dct_calibration_level *l = &c->torque_levels[i];
        char base[64];
        snprintf(base, sizeof base, "calibration.torque_levels[%u]", i);
        v_base(v, "%s", base);
        TRY(v_range_note(v, "input_torque_Nm", l->input_torque_Nm, B_OPEN, 0.0, B_CLOSED, 1e4,
                         "a drive torque in (0, 10000] N m"));
        if (i > 0 && !(l->input_torque_Nm > c->torque_levels[i - 1].input_torque_Nm)) {
            char shown[48];
            snprintf(shown, sizeof shown, "%g", l->input_torque_Nm);
            return v_fail(v, DCT_ERR_VALUE, "input_torque_Nm", shown, "a torque above the previous level's %g N m",
                          c->torque_levels[i - 1].input_torque_Nm);
        }
        TRY(v_reference(v, base, &l->reference));
        TRY(v_limits(v, base, &l->limits, p));
    }
    return DCT_OK;
}

static bool ascii_letter(char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
}

static bool ascii_digit(char c)
{
    return c >= '0' && c <= '9';
}

/// [A-Za-z][A-Za-z0-9_]*: the prefix starts C-identifier-like names in DCM and CDFX files.
static bool table_prefix_ok(const char *s)
{
    if (!ascii_letter(s[0])) return false;
    for (const char *c = s + 1; *c != '\0'; ++c) {
        if (!ascii_letter(*c) && !ascii_digit(*c) && *c != '_') return false;
    }
    return true;
}

/// Only the method family is checked here; the NLopt algorithm after "nlopt:" is
/// checked by the search module, which knows NLopt's names.
static bool calibration_method_ok(const char *m)
{
    static const char nlopt_prefix[] = "nlopt:";
    return strcmp(m, "grid") == 0 || strcmp(m, "grid:levels") == 0 || strcmp(m, "ipopt") == 0 ||
           strcmp(m, "nlopt") == 0 ||
           (strncmp(m, nlopt_prefix, sizeof nlopt_prefix - 1) == 0 && m[sizeof nlopt_prefix - 1] != '\0');
}

static dct_status v_calibration(vctx *v, const dct_problem *p)
{
    const dct_calibration_def *c = &p->calibration;

    const dct_calibration_weights *w = &c->weights;
    v_base(v, "calibration.weights");
    // cost = sum of weight * metric / reference: bounding both keeps every cost finite
    // (each weight / reference at most 1e9) and every term meaningful (docs/problem-format.md).
    static const char *const weight_keys[] = {"hub_speed_std", "stick_slip", "friction_loss", "shift_time"};
    const double weights[] = {w->hub_speed_std, w->stick_slip, w->friction_loss, w->shift_time};
    for (unsigned k = 0; k < 4; ++k) {
        TRY(v_nonneg(v, weight_keys[k], weights[k]));
        TRY(v_within(v, weight_keys[k], weights[k], 0.0, CALIBRATION_MAX_WEIGHT, COST_FINITE));
    }
    if (w->hub_speed_std == 0.0 && w->stick_slip == 0.0 && w->friction_loss == 0.0 && w->shift_time == 0.0) {
        return v_fail(v, DCT_ERR_VALUE, "", NULL,
                      "at least one weight > 0 (hub_speed_std, stick_slip, friction_loss and shift_time are all 0)");
    }

    TRY(v_reference(v, "calibration", &c->reference));
    TRY(v_limits(v, "calibration", &c->limits, p));

    v_base(v, "calibration");
    if (c->dense_grid_count != 2) { // the schema asks for exactly 2; a second guard
        return v_fail(v, DCT_ERR_VALUE, "dense_grid", NULL, "exactly 2 entries [N, M]");
    }
    for (unsigned k = 0; k < 2; ++k) {
        if (c->dense_grid[k] < CALIBRATION_MIN_GRID || c->dense_grid[k] > CALIBRATION_MAX_GRID) {
            char field[32], shown[32];
            snprintf(field, sizeof field, "dense_grid[%u]", k);
            snprintf(shown, sizeof shown, "%u (default)", c->dense_grid[k]);
            return v_fail(v, DCT_ERR_VALUE, field, shown, "a value in [%d, %d] (grid points along %s)",
                          CALIBRATION_MIN_GRID, CALIBRATION_MAX_GRID, k == 0 ? "the rise rate" : "the max pressure");
        }
    }

    unsigned n = c->life_point_count;
    if (n < CALIBRATION_MIN_LIFE_POINTS || n > DCT_CALIBRATION_MAX_LIFE_POINTS) { // the schema checks it first
        char shown[48];
        snprintf(shown, sizeof shown, "%u values", n);
        return v_fail(v, DCT_ERR_VALUE, "life_points_km", shown, "%d to %d values", CALIBRATION_MIN_LIFE_POINTS,
                      DCT_CALIBRATION_MAX_LIFE_POINTS);
    }
    if (c->life_points_km[0] != 0.0) {
        return v_fail(v, DCT_ERR_VALUE, "life_points_km[0]", NULL, "0 (the life axis starts with a new clutch)");
    }
    TRY(v_axis(v, "life_points_km", c->life_points_km, n, true, B_CLOSED, 0.0, B_NONE, 0.0));
    char last[48];
    snprintf(last, sizeof last, "life_points_km[%u]", n - 1);
    if (c->life_points_km[n - 1] < 300000.0) {
        return v_fail(v, DCT_ERR_VALUE, last, NULL, ">= 300000 (the life axis must reach the end of clutch life)");
    }
    TRY(v_within(v, last, c->life_points_km[n - 1], 0.0, CALIBRATION_MAX_LIFE_KM, PLAUSIBLE));

    if (!calibration_method_ok(c->method)) {
        bool empty_suffix = strcmp(c->method, "nlopt:") == 0;
        return v_fail(v, DCT_ERR_VALUE, "method", c->method, "%s",
                      empty_suffix ? "an NLopt algorithm name after 'nlopt:', e.g. nlopt:LN_BOBYQA"
                                   : "one of grid, grid:levels, ipopt, nlopt or nlopt:<NLopt algorithm name>");
    }
    if (c->max_evaluations < CALIBRATION_MIN_EVALUATIONS || c->max_evaluations > CALIBRATION_MAX_EVALUATIONS) {
        char shown[32];
        snprintf(shown, sizeof shown, "%u (default)", c->max_evaluations);
        return v_fail(v, DCT_ERR_VALUE, "max_evaluations", shown, "a value in [%d, %d]", CALIBRATION_MIN_EVALUATIONS,
                      CALIBRATION_MAX_EVALUATIONS);
    }
    TRY(v_positive(v, "time_limit_s", c->time_limit_s));
    TRY(v_within(v, "time_limit_s", c->time_limit_s, CALIBRATION_MIN_TIME_LIMIT_S, CALIBRATION_MAX_TIME_LIMIT_S,
                 "from 0.01 s, shorter stops before the first evaluation, to a week per life point"));
    // The smooth count divides by the scale squared: a tiny one gives 0/0 at zero slip.
    TRY(v_positive(v, "stick_slip_soft_scale_radps", c->stick_slip_soft_scale_radps));
    TRY(v_within(v, "stick_slip_soft_scale_radps", c->stick_slip_soft_scale_radps, 1e-6, 1e3, COST_FINITE));
    TRY(v_positive_upto(v, "failure_penalty", c->failure_penalty, CALIBRATION_MAX_PENALTY, COST_FINITE));
    if (!table_prefix_ok(c->table_prefix)) {
        return v_fail(v, DCT_ERR_VALUE, "table_prefix", c->table_prefix,
                      "a name matching [A-Za-z][A-Za-z0-9_]* (it starts every table and label name)");
    }
    return DCT_OK;
}

/// The problem name is also the CDFX SHORT-NAME of the calibrated system: an identifier.
static dct_status v_problem_name(vctx *v, const dct_problem *p)
{
    v->base[0] = '\0';
    TRY(v_name(v, "name", p->name));
    if (!ascii_letter(p->name[0])) {
        return v_fail(v, DCT_ERR_VALUE, "name", p->name,
                      "a name that starts with a letter ([A-Za-z][A-Za-z0-9_]*; it names the calibrated system)");
    }
    return DCT_OK;
}

/// Backlash of each mesh (docs/problem-format.md): the normal backlash j_n along the line of
/// action. New gears have 3-6 % of the module; more than 20 % of it is not a meshing pair.
static dct_status v_mesh_backlash(vctx *v, const dct_problem *p)
{
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        const dct_mesh_def *m = &p->meshes[i];
        v_base(v, "meshes[%u]", i);
        TRY(v_range_note(v, "backlash_um", m->backlash_um, B_CLOSED, 0.0, B_CLOSED, 200.0 * m->normal_module_mm,
                         "at most 20 % of normal_module_mm"));
    }
    return DCT_OK;
}

/// solver.damping_scale: the sensitivity factor on every damping coefficient (docs/model.md).
static dct_status v_damping_scale(vctx *v, const dct_problem *p)
{
    v_base(v, "solver");
    return v_range_note(v, "damping_scale", p->solver.damping_scale, B_CLOSED, 0.1, B_CLOSED, 10.0,
                        "a factor on every shaft, mesh and bearing damping coefficient");
}

dct_status dct_problem_validate(const char *file, const key_map *km, dct_problem_error *err, dct_problem *p)
{
    vctx ctx = {.file = file, .km = km, .err = err};
    vctx *v = &ctx;
    TRY(v_problem_name(v, p));
    TRY(v_bodies(v, p));
    TRY(v_shafts(v, p));
    TRY(v_frictions(v, p));
    TRY(v_friction_gradients(v, p));
    TRY(v_clutches(v, p));
    TRY(v_meshes(v, p));
    TRY(v_mesh_backlash(v, p));
    TRY(v_engine(v, p));
    TRY(v_torque_sources(v, p));
    TRY(v_vehicle(v, p));
    TRY(v_shift(v, p));
    TRY(v_shift_control(v, p));
    TRY(v_initial(v, p));
    TRY(v_solver(v, p));
    TRY(v_damping_scale(v, p));
    TRY(v_metrics(v, p));
    TRY(v_sync_metrics(v, p));
    TRY(v_shift_cross_keys(v, p));
    TRY(v_calibration(v, p));
    TRY(v_calibration_extra(v, p));
    TRY(v_calibration_levels(v, p));
    return DCT_OK;
}
