// SPDX-License-Identifier: MIT
/// Search module front: defaults, the method registry and its name table, the
/// parameter table, validation and the dispatcher.
#include <assert.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "base/clock.h"
#include "base/decimal.h"
#include "search/search_impl.h"

/// The registry: adding a method = one file defining a dct_search_method + one line here.
static const dct_search_method *const registry[] = {
    &dct_search_method_grid,        &dct_search_method_grid_levels, &dct_search_method_nlopt_default,
    &dct_search_method_nlopt_named, &dct_search_method_ipopt,
};
#define REGISTRY_COUNT (sizeof registry / sizeof registry[0])

dct_search_problem dct_search_problem_default(void)
{
    dct_search_problem p;
    memset(&p, 0, sizeof p);
    p.name = "problem";
    p.stage = "stage";
    p.lower[0] = p.lower[1] = 0.0;
    p.upper[0] = p.upper[1] = 1.0;
    p.constraint_scale[0] = p.constraint_scale[1] = 1.0;
    p.failure_cost = 1e3;
    return p;
}

dct_search_def dct_search_def_default(void)
{
    dct_search_def d;
    memset(&d, 0, sizeof d);
    snprintf(d.method, sizeof d.method, "%s", "nlopt");
    d.stop.max_evals = 500;
    d.stop.max_wall_s = 1800.0;
    d.stop.xtol_abs = 1e-4;
    d.stop.ftol_rel = 1e-10;
    d.stop.ftol_abs = 0.0;
    d.stop.max_iter = 200;
    d.seed = 20200417UL;
    d.grid_n = 25;
    d.grid_m = 25;
    snprintf(d.global_algorithm, sizeof d.global_algorithm, "%s", "GN_DIRECT_L");
    snprintf(d.local_algorithm, sizeof d.local_algorithm, "%s", "LN_COBYLA");
    d.global_evals = 30;
    d.polish_step = 0.05;
    d.initial_step = 0.25;
    d.population = 0;
    d.penalty_weight = 2.0;
    d.auglag_local = true;
    d.fd_step = 0.03;
    d.ipopt_grid_start = true;
    d.ipopt_tol = 1e-7;
    d.ipopt_acceptable_tol = 1e-3;
    d.ipopt_starts = 2;
    d.ipopt_start_margin = 0.1;
    d.ipopt_first_step = 0.1;
    d.ipopt_mu_init = 1e-2;
    d.warm_start = false; // opt-in: 3x fewer simulations, some rows slightly worse (results/bench_calibrate.md)
    d.warm_max_evals = 16;
    d.warm_global_evals = 5;
    d.warm_distinct = 0.1;
    d.noise_stop = false;
    d.cost_noise_rel = 5e-5;
    d.stall_evals = 6;
    return d;
}

#define OFF(field) offsetof(dct_search_def, field)

static const dct_search_param common_params[] = {
    {"method", DCT_SEARCH_PARAM_STRING, OFF(method), 0, 0, "", "registry name, e.g. nlopt:LN_BOBYQA"},
    {"seed", DCT_SEARCH_PARAM_ULONG, OFF(seed), 0, 4294967295.0, "", "nlopt_srand seed of every NLopt run"},
    {"max_evals", DCT_SEARCH_PARAM_UINT, OFF(stop.max_evals), 1, 1e9, "", "budget of real evaluations"},
    {"max_wall_s", DCT_SEARCH_PARAM_DOUBLE, OFF(stop.max_wall_s), 1e-3, 1e9, "s", "wall-time limit of one run"},
    {"xtol_abs", DCT_SEARCH_PARAM_DOUBLE, OFF(stop.xtol_abs), 0, 1, "", "step tolerance, normalised units"},
    {"ftol_rel", DCT_SEARCH_PARAM_DOUBLE, OFF(stop.ftol_rel), 0, 1, "", "relative cost tolerance, 0 = off"},
    {"ftol_abs", DCT_SEARCH_PARAM_DOUBLE, OFF(stop.ftol_abs), 0, 1e9, "", "absolute cost tolerance, 0 = off"},
    {"max_iter", DCT_SEARCH_PARAM_UINT, OFF(stop.max_iter), 1, 1e7, "", "Ipopt iteration limit"},
};

#undef OFF

size_t dct_search_method_count(void)
{
    return REGISTRY_COUNT;
}

const dct_search_method_info *dct_search_method_at(size_t i)
{
    return i < REGISTRY_COUNT ? &registry[i]->info : NULL;
}

static const dct_search_method *method_find(const char *name, const char **suffix)
{
    if (!name) return NULL;
    for (size_t i = 0; i < REGISTRY_COUNT; ++i) {
        const dct_search_method_info *in = &registry[i]->info;
        size_t len = strlen(in->name);
        if (in->takes_suffix ? strncmp(name, in->name, len) == 0 : strcmp(name, in->name) == 0) {
            if (suffix) *suffix = name + len;
            return registry[i];
        }
    }
    return NULL;
}

const dct_search_method_info *dct_search_method_find(const char *name, const char **suffix)
{
    const dct_search_method *m = method_find(name, suffix);
    return m ? &m->info : NULL;
}

const dct_search_param *dct_search_common_params(size_t *count)
{
    if (count) *count = sizeof common_params / sizeof common_params[0];
    return common_params;
}

static const dct_search_param *param_find(const char *name)
{
    for (size_t i = 0; i < sizeof common_params / sizeof common_params[0]; ++i)
        if (strcmp(common_params[i].name, name) == 0) return &common_params[i];
    for (size_t m = 0; m < REGISTRY_COUNT; ++m) {
        const dct_search_method_info *in = &registry[m]->info;
        for (size_t i = 0; i < in->param_count; ++i)
            if (strcmp(in->params[i].name, name) == 0) return &in->params[i];
    }
    return NULL;
}

static void msgf(char *msg, size_t size, const char *fmt, const char *a, const char *b, const char *c)
{
    if (msg && size > 0) snprintf(msg, size, fmt, a, b, c);
}

/// The problem file's strict decimal grammar (decimal.h): no hex, inf, nan or spaces.
static bool parse_double(const char *s, double *out)
{
    if (!dct_decimal_syntax_ok(s, strlen(s))) return false;
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || !end || *end != '\0' || errno == ERANGE || !isfinite(v)) return false;
    *out = v == 0.0 ? 0.0 : v; // -0 is read as 0 (docs/cli.md): the tables' note would print "-0"
    return true;
}

/// A whole number as on the rest of the command line (docs/cli.md "Numbers"): decimal digits
/// only, no sign, no leading zero, no fraction or exponent ("6.0", "1e1" and "+3" are refused).
static bool parse_whole(const char *s, double *out)
{
    size_t len = strlen(s);
    if (len == 0 || len > 19 || strspn(s, "0123456789") != len || (s[0] == '0' && len > 1)) return false;
    *out = (double)strtoull(s, NULL, 10);
    return true;
}

dct_status dct_search_def_set(dct_search_def *def, const char *name, const char *value, char *msg, size_t msg_size)
{
    assert(def && name && value);
    const dct_search_param *p = param_find(name);
    if (!p) {
        msgf(msg, msg_size, "search parameter \"%s\": unknown name%s%s", name, "", "");
        return DCT_ERR_REFERENCE;
    }
    char range[96];
    snprintf(range, sizeof range, "%.15g..%.15g", p->min, p->max); // 0.1, not 0.10000000000000001
    char *field = (char *)def + p->offset;
    double v = 0.0;
    switch (p->type) {
    case DCT_SEARCH_PARAM_UINT:
    case DCT_SEARCH_PARAM_ULONG:
        if (!parse_whole(value, &v) || v < p->min || v > p->max) {
            msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": expected an integer in %s", name, value, range);
            return DCT_ERR_VALUE;
        }
        if (p->type == DCT_SEARCH_PARAM_UINT)
            *(unsigned *)(void *)field = (unsigned)v;
        else
            *(unsigned long *)(void *)field = (unsigned long)v;
        return DCT_OK;
    case DCT_SEARCH_PARAM_DOUBLE:
        if (!parse_double(value, &v) || v < p->min || v > p->max) {
            msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": expected a number in %s", name, value, range);
            return DCT_ERR_VALUE;
        }
        *(double *)(void *)field = v;
        return DCT_OK;
    case DCT_SEARCH_PARAM_BOOL: {
        // The problem file's booleans (docs/problem-format.md): true/false, yes/no, on/off in any
        // letter case, so that `--set warm_start=...` takes what `calibration.warm_start:` takes.
        static const char *const words[] = {"true", "false", "yes", "no", "on", "off"};
        for (size_t w = 0; w < sizeof words / sizeof words[0]; ++w) {
            if (strcasecmp(value, words[w]) == 0) {
                *(bool *)(void *)field = w % 2 == 0;
                return DCT_OK;
            }
        }
        msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": expected true or false (or yes/no, on/off)%s", name,
             value, "");
        return DCT_ERR_VALUE;
    }
    case DCT_SEARCH_PARAM_STRING:
        if (strlen(value) >= DCT_SEARCH_NAME_MAX || value[0] == '\0') {
            msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": expected a non-empty name shorter than %s", name,
                 value, "64 characters");
            return DCT_ERR_VALUE;
        }
        snprintf(field, DCT_SEARCH_NAME_MAX, "%s", value);
        return DCT_OK; // names are checked by dct_search_def_validate
    case DCT_SEARCH_PARAM_LEVELS: {
        dct_search_levels lv;
        memset(&lv, 0, sizeof lv);
        const char *s = value;
        char item[64];
        while (*s) {
            size_t n = strcspn(s, ",");
            if (n >= sizeof item || lv.count >= DCT_SEARCH_MAX_LEVELS) {
                msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": expected at most %s comma-separated numbers",
                     name, value, "16");
                return DCT_ERR_VALUE;
            }
            memcpy(item, s, n);
            item[n] = '\0';
            if (!parse_double(item, &lv.value[lv.count])) {
                msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": \"%s\" is not a number", name, value, item);
                return DCT_ERR_VALUE;
            }
            ++lv.count;
            s += n;
            if (*s == ',' && *++s == '\0') { // "1,": an empty last item, as "1,,2" is
                msgf(msg, msg_size, "search parameter \"%s\" = \"%s\": \"%s\" is not a number", name, value, "");
                return DCT_ERR_VALUE;
            }
        }
        *(dct_search_levels *)(void *)field = lv;
        return DCT_OK;
    }
    case DCT_SEARCH_PARAM_TYPE_COUNT:
        break;
    }
    assert(0 && "bad parameter type");
    return DCT_ERR_VALUE;
}

char *dct_search_param_format(const dct_search_def *def, const dct_search_param *p, char *buf, size_t size)
{
    assert(def && p && buf && size > 0);
    const char *field = (const char *)def + p->offset;
    switch (p->type) {
    case DCT_SEARCH_PARAM_UINT:
        snprintf(buf, size, "%u", *(const unsigned *)(const void *)field);
        break;
    case DCT_SEARCH_PARAM_ULONG:
        snprintf(buf, size, "%lu", *(const unsigned long *)(const void *)field);
        break;
    case DCT_SEARCH_PARAM_DOUBLE:
        snprintf(buf, size, "%.17g", *(const double *)(const void *)field);
        break;
    case DCT_SEARCH_PARAM_BOOL:
        snprintf(buf, size, "%s", *(const bool *)(const void *)field ? "true" : "false");
        break;
    case DCT_SEARCH_PARAM_STRING:
        snprintf(buf, size, "%s", field);
        break;
    case DCT_SEARCH_PARAM_LEVELS: {
        const dct_search_levels *lv = (const dct_search_levels *)(const void *)field;
        size_t len = 0;
        buf[0] = '\0';
        for (unsigned i = 0; i < lv->count && len + 1 < size; ++i) {
            int n = snprintf(buf + len, size - len, "%s%.17g", i ? "," : "", lv->value[i]);
            if (n < 0) break;
            len += (size_t)n;
        }
        break;
    }
    case DCT_SEARCH_PARAM_TYPE_COUNT:
        buf[0] = '\0';
        break;
    }
    return buf;
}

bool dct_search_label_ok(const char *s)
{
    if (!s || !*s) return false;
    for (const unsigned char *c = (const unsigned char *)s; *c; ++c)
        if (*c < 0x20 || *c == 0x7f || *c == '|') return false;
    return true;
}

static dct_status check_range_param(const dct_search_def *def, const dct_search_param *p, char *msg, size_t size)
{
    const char *field = (const char *)def + p->offset;
    double v;
    switch (p->type) {
    case DCT_SEARCH_PARAM_UINT:
        v = *(const unsigned *)(const void *)field;
        break;
    case DCT_SEARCH_PARAM_ULONG:
        v = (double)*(const unsigned long *)(const void *)field;
        break;
    case DCT_SEARCH_PARAM_DOUBLE:
        v = *(const double *)(const void *)field;
        break;
    case DCT_SEARCH_PARAM_LEVELS:
        v = ((const dct_search_levels *)(const void *)field)->count;
        break;
    default:
        return DCT_OK;
    }
    if (!(v >= p->min && v <= p->max)) {
        if (msg && size)
            snprintf(msg, size, "search parameter \"%s\" = %.17g: expected %.17g..%.17g", p->name, v, p->min, p->max);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

/// Private: problem checks shared with the gradient helpers' callers.
static dct_status problem_check(const dct_search_problem *p, char *msg, size_t size)
{
    if (!p || !p->objective) {
        if (msg && size) snprintf(msg, size, "search problem: no objective callback");
        return DCT_ERR_VALUE;
    }
    if (!dct_search_label_ok(p->name) || !dct_search_label_ok(p->stage)) {
        if (msg && size)
            snprintf(msg, size,
                     "search problem: name \"%s\" / stage \"%s\": expected non-empty labels without '|' "
                     "or control characters",
                     p->name ? p->name : "(null)", p->stage ? p->stage : "(null)");
        return DCT_ERR_VALUE;
    }
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) {
        if (!(isfinite(p->lower[i]) && isfinite(p->upper[i]) && p->lower[i] < p->upper[i])) {
            if (msg && size)
                snprintf(msg, size, "search problem \"%s\": bounds of x%d = [%g, %g]: expected finite lower < upper",
                         p->name, i, p->lower[i], p->upper[i]);
            return DCT_ERR_VALUE;
        }
    }
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) {
        if (!(isfinite(p->constraint_scale[i]) && p->constraint_scale[i] > 0.0)) {
            if (msg && size)
                snprintf(msg, size, "search problem \"%s\": constraint_scale[%d] = %g: expected a finite value > 0",
                         p->name, i, p->constraint_scale[i]);
            return DCT_ERR_VALUE;
        }
    }
    if (!isfinite(p->failure_cost)) {
        if (msg && size)
            snprintf(msg, size, "search problem \"%s\": failure_cost = %g: expected a finite value", p->name,
                     p->failure_cost);
        return DCT_ERR_VALUE;
    }
    return DCT_OK;
}

dct_status dct_search_def_validate(const dct_search_def *def, const dct_search_problem *problem, char *msg,
                                   size_t msg_size)
{
    if (msg && msg_size) msg[0] = '\0';
    if (!def) return DCT_ERR_VALUE;
    dct_status st = problem_check(problem, msg, msg_size);
    if (st != DCT_OK) return st;
    const char *suffix = NULL;
    const dct_search_method *m = method_find(def->method, &suffix);
    if (!m) {
        if (msg && msg_size) {
            size_t len = (size_t)snprintf(msg, msg_size, "search method \"%s\": unknown; expected one of", def->method);
            for (size_t i = 0; i < REGISTRY_COUNT && len < msg_size; ++i)
                len += (size_t)snprintf(msg + len, msg_size - len, " %s%s", registry[i]->info.name,
                                        registry[i]->info.takes_suffix ? "<NAME>" : "");
        }
        return DCT_ERR_REFERENCE;
    }
    size_t nc = sizeof common_params / sizeof common_params[0];
    for (size_t i = 0; i < nc; ++i)
        if ((st = check_range_param(def, &common_params[i], msg, msg_size)) != DCT_OK) return st;
    for (size_t i = 0; i < m->info.param_count; ++i)
        if ((st = check_range_param(def, &m->info.params[i], msg, msg_size)) != DCT_OK) return st;
    // The NLopt names are checked whatever the method: a --set applies to every method a command
    // runs (compare runs them all), and a misspelt one must not pass unseen under a grid.
    const char *names[2][2] = {{"global_algorithm", def->global_algorithm}, {"local_algorithm", def->local_algorithm}};
    for (int i = 0; i < 2; ++i) {
        if (!dct_search_nlopt_name_ok(names[i][1])) {
            if (msg && msg_size)
                snprintf(msg, msg_size,
                         "search parameter \"%s\" = \"%s\": not an NLopt algorithm name (expected e.g. GN_DIRECT_L, "
                         "GN_CRS2_LM, LN_BOBYQA, LN_COBYLA, as nlopt_algorithm_from_string spells them)",
                         names[i][0], names[i][1]);
            return DCT_ERR_REFERENCE;
        }
    }
    if (!(def->stop.max_wall_s > 0.0)) {
        if (msg && msg_size)
            snprintf(msg, msg_size, "search parameter \"max_wall_s\" = %g: expected > 0", def->stop.max_wall_s);
        return DCT_ERR_VALUE;
    }
    return m->validate ? m->validate(suffix, def, problem, msg, msg_size) : DCT_OK;
}

const char *dct_search_phase_name(dct_search_phase phase)
{
    static const char *const names[DCT_SEARCH_PHASE_COUNT] = {"grid", "global", "local", "start", "nlp", "gradient"};
    return (unsigned)phase < DCT_SEARCH_PHASE_COUNT ? names[phase] : "unknown";
}

const char *dct_search_stop_reason_name(dct_search_stop_reason reason)
{
    static const char *const names[DCT_SEARCH_STOP_REASON_COUNT] = {"method", "budget", "wall_time", "error",
                                                                    "interrupted"};
    return (unsigned)reason < DCT_SEARCH_STOP_REASON_COUNT ? names[reason] : "unknown";
}

void dct_search_result_clear(dct_search_result *result)
{
    if (!result) return;
    free(result->trials);
    memset(result, 0, sizeof *result);
}

dct_status dct_search_result_copy(dct_search_result *dst, const dct_search_result *src)
{
    *dst = *src;
    dst->trials = NULL;
    if (src->n_trials > 0) {
        dst->trials = malloc(src->n_trials * sizeof *dst->trials);
        if (!dst->trials) {
            dst->n_trials = 0;
            return DCT_ERR_NOMEM;
        }
        memcpy(dst->trials, src->trials, src->n_trials * sizeof *dst->trials);
    }
    return DCT_OK;
}

dct_status dct_search_run(const dct_search_problem *problem, const dct_search_def *def, dct_search_cache *cache,
                          dct_evalstore *store, dct_search_result *out)
{
    assert(out);
    memset(out, 0, sizeof *out);
    out->best.status = DCT_ERR_VALUE;
    out->final.status = DCT_ERR_VALUE;
    out->best.cost = out->final.cost = NAN;
    out->best.smooth_cost = out->final.smooth_cost = NAN;
    snprintf(out->best.reason, sizeof out->best.reason, "no successful evaluation");
    snprintf(out->final.reason, sizeof out->final.reason, "the method returned no point");
    if (def) {
        snprintf(out->method, sizeof out->method, "%s", def->method);
        out->seed = def->seed;
    }
    dct_status st = dct_search_def_validate(def, problem, out->method_status, sizeof out->method_status);
    if (st != DCT_OK) {
        out->stop_reason = DCT_SEARCH_STOP_ERROR;
        return st;
    }
    const char *suffix = NULL;
    const dct_search_method *m = method_find(def->method, &suffix);
    dct_search_ctx ctx;
    st = dct_search_ctx_init(&ctx, problem, def, cache, store, out);
    if (st == DCT_OK) st = m->run(&ctx, suffix);
    if (st == DCT_OK && ctx.nomem) st = DCT_ERR_NOMEM;
    if (st == DCT_OK && out->n_store_errors > 0) st = DCT_ERR_IO;
    if (st != DCT_OK) out->stop_reason = DCT_SEARCH_STOP_ERROR;
    out->wall_s = dct_monotonic_s() - ctx.t0_s;
    dct_search_ctx_free(&ctx);
    return st;
}
