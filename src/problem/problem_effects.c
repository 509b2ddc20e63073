// SPDX-License-Identifier: MIT
// The `effects` section of a problem file (docs/problem-format.md, docs/effects.md): its
// libcyaml fields, built from the effect library's table (the one source of the names, keys
// and ranges), and its checks, which compile it into dct_problem.effects.
#include <assert.h>
#include <stdio.h>
#include <string.h>
#include <threads.h>

#include "problem/problem_impl.h"

cyaml_schema_field_t dct_problem_effect_fields[DCT_PROBLEM_MAX_EFFECTS + 1];
static cyaml_schema_field_t param_fields[DCT_PROBLEM_MAX_EFFECTS][DCT_EFFECT_MAX_PARAMS + 1];
static once_flag schema_once = ONCE_FLAG_INIT;

typedef double effect_row[DCT_EFFECT_MAX_PARAMS];

static void build_schema(void)
{
    size_t n = dct_effect_count();
    assert(n <= DCT_PROBLEM_MAX_EFFECTS);
    for (size_t i = 0; i < n && i < DCT_PROBLEM_MAX_EFFECTS; ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        for (unsigned p = 0; p < e->param_count; ++p) {
            // Every key is required: a problem file states the whole effect, no typical fill-in.
            param_fields[i][p] = (cyaml_schema_field_t){
                .key = e->params[p].key,
                .data_offset = (uint32_t)(p * sizeof(double)),
                .value = {CYAML_VALUE_FLOAT(CYAML_FLAG_DEFAULT, double)},
            };
        }
        dct_problem_effect_fields[i] = (cyaml_schema_field_t){
            .key = e->name,
            .data_offset = (uint32_t)(i * sizeof(effect_row)),
            .value = {CYAML_VALUE_MAPPING(CYAML_FLAG_OPTIONAL, effect_row, param_fields[i])},
        };
    }
}

void dct_problem_effects_schema_init(void)
{
    call_once(&schema_once, build_schema);
}

/// The text the file gave at path ("" when absent).
static const char *given_text(const key_map *km, const char *path)
{
    const key_entry *e = dct_problem_key_map_find(km, path);
    return e != NULL && e->kind == NODE_SCALAR ? km->chars + e->text_off : "";
}

/// Who set each field of dct_effects first: effect index and parameter, or -1.
typedef struct field_owner {
    int effect;
    unsigned param;
} field_owner;

enum {
    EFFECT_FIELD_COUNT = sizeof(dct_effects) / sizeof(double)
};

/// Effect i's parameters: each in its documented range, and a field another given effect
/// shares (hydraulic_lag and pressure_overshoot share the lag) at the same value.
static dct_status check_effect(const char *file, const key_map *km, dct_problem_error *err, const dct_problem *p,
                               size_t i, field_owner *owners)
{
    const dct_effect_info *e = dct_effect_at(i);
    for (unsigned k = 0; k < e->param_count; ++k) {
        const dct_effect_param *pp = &e->params[k];
        double v = p->effects_given.value[i][k];
        char path[PATH_CAP];
        snprintf(path, sizeof path, "effects.%s.%s", e->name, pp->key);
        unsigned line = dct_problem_key_map_line(km, path);
        if (!(v >= pp->min && v <= pp->max)) {
            bool unit = strcmp(pp->unit, "-") != 0;
            return dct_problem_set_error(err, DCT_ERR_VALUE, file, line,
                                         "key '%s': value '%s': expected a value in [%g, %g]%s%s (docs/effects.md)",
                                         path, given_text(km, path), pp->min, pp->max, unit ? " " : "",
                                         unit ? pp->unit : "");
        }
        field_owner *o = &owners[pp->offset / sizeof(double)];
        if (o->effect < 0) {
            *o = (field_owner){(int)i, k};
            continue;
        }
        double first = p->effects_given.value[o->effect][o->param];
        if (memcmp(&first, &v, sizeof v) != 0) {
            const dct_effect_info *fe = dct_effect_at((size_t)o->effect);
            char first_path[PATH_CAP];
            snprintf(first_path, sizeof first_path, "effects.%s.%s", fe->name, fe->params[o->param].key);
            return dct_problem_set_error(err, DCT_ERR_VALUE, file, line,
                                         "key '%s': value '%s': expected %s, the value of %s (line %u): both set one "
                                         "plant parameter",
                                         path, given_text(km, path), given_text(km, first_path), first_path,
                                         dct_problem_key_map_line(km, first_path));
        }
    }
    return DCT_OK;
}

dct_status dct_problem_validate_effects(const char *file, const key_map *km, dct_problem_error *err, dct_problem *p)
{
    field_owner owners[EFFECT_FIELD_COUNT];
    for (size_t k = 0; k < EFFECT_FIELD_COUNT; ++k) {
        owners[k] = (field_owner){-1, 0};
    }
    memset(&p->effects, 0, sizeof p->effects);
    for (size_t i = 0; i < dct_effect_count() && i < DCT_PROBLEM_MAX_EFFECTS; ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        if (!dct_problem_key_map_has(km, "effects.%s", e->name)) {
            continue;
        }
        dct_status st = check_effect(file, km, err, p, i, owners);
        if (st != DCT_OK) {
            return st;
        }
        dct_effect_switch_on(e, p->effects_given.value[i], &p->effects);
    }
    // The same checks as --effect's (a file cannot fail them once the ranges hold; kept for
    // the day an effect gains a rule of its own).
    char why[512];
    if (dct_effects_check(&p->effects, why, sizeof why) != DCT_OK) {
        return dct_problem_set_error(err, DCT_ERR_VALUE, file, dct_problem_key_map_line(km, "effects"),
                                     "key 'effects': %s", why);
    }
    return DCT_OK;
}
