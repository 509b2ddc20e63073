// SPDX-License-Identifier: MIT
/// Foreign plant variants (docs/blindtest.md): drawn from a seed, applied to a problem and to
/// the run options, and written into synth's truth file.
#include "dctcal/variant.h"
#include "diagnose/rng.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "diagnose/variant_json.h"

const char *dct_plant_mode_name(dct_plant_mode mode)
{
    return mode == DCT_PLANT_OWN ? "own" : mode == DCT_PLANT_FOREIGN ? "foreign" : "";
}

dct_plant_mode dct_plant_mode_parse(const char *name)
{
    if (name && strcmp(name, "own") == 0) return DCT_PLANT_OWN;
    if (name && strcmp(name, "foreign") == 0) return DCT_PLANT_FOREIGN;
    return DCT_PLANT_MODE_COUNT;
}

static double log_uniform(uint64_t *s, double lo, double hi)
{
    return exp(diag_rng_uniform(s, log(lo), log(hi)));
}

void dct_plant_variant_identity(const dct_problem *p, dct_plant_variant *v)
{
    memset(v, 0, sizeof *v);
    v->body_count = p->body_count < DCT_PROBLEM_MAX_BODIES ? p->body_count : DCT_PROBLEM_MAX_BODIES;
    v->shaft_count = p->shaft_count < DCT_PROBLEM_MAX_BODIES ? p->shaft_count : DCT_PROBLEM_MAX_BODIES;
    v->mesh_count = p->mesh_count < DCT_PROBLEM_MAX_MESHES ? p->mesh_count : DCT_PROBLEM_MAX_MESHES;
    v->friction_count = p->friction_count < 8 ? p->friction_count : 8;
    for (unsigned i = 0; i < v->body_count; ++i) v->inertia_factor[i] = 1.0;
    for (unsigned i = 0; i < v->shaft_count; ++i) v->stiffness_factor[i] = v->shaft_damping_factor[i] = 1.0;
    for (unsigned i = 0; i < v->mesh_count; ++i) v->mesh_damping_ratio[i] = p->meshes[i].damping_ratio;
    for (unsigned i = 0; i < v->friction_count; ++i) v->friction_factor[i] = 1.0;
    v->rolling_resistance_factor = v->aero_drag_factor = v->vehicle_mass_factor = 1.0;
    v->damping_scale = p->solver.damping_scale > 0.0 ? p->solver.damping_scale : 1.0;
    v->recorder_cutoff_hz = p->metrics.sensor_cutoff_hz;
    for (int k = 0; k < DCT_VARIANT_SPEED_COUNT; ++k) v->speed_gain[k] = 1.0;
    v->torque_report_gain = 1.0;
}

/// A shaft inside the transmission: neither end is the engine nor the vehicle's wheel body
/// (the damper and the half shafts are characterised parts; the internal shafts' stiffness
/// is an estimate, problems/sedan_dct6.yaml, so its range is wider).
static bool internal_shaft(const dct_problem *p, const dct_shaft_def *sh)
{
    const char *engine = p->engine ? p->engine->body : NULL, *wheels = p->vehicle ? p->vehicle->body : NULL;
    bool touches_engine = engine && (strcmp(sh->from, engine) == 0 || strcmp(sh->to, engine) == 0);
    bool touches_wheels = wheels && (strcmp(sh->from, wheels) == 0 || strcmp(sh->to, wheels) == 0);
    return !touches_engine && !touches_wheels;
}

dct_status dct_plant_variant_draw(const dct_problem *p, uint64_t seed, dct_plant_variant *v)
{
    dct_plant_variant_identity(p, v);
    if (p->friction_count > 8 || p->body_count > DCT_PROBLEM_MAX_BODIES || p->shaft_count > DCT_PROBLEM_MAX_BODIES ||
        p->mesh_count > DCT_PROBLEM_MAX_MESHES) {
        return DCT_ERR_VALUE;
    }
    v->seed = seed;
    uint64_t rng = seed * 0xD1B54A32D192ED03ULL + 0x5EED;
    // The order of the draws is part of the format: a seed names one variant for good.
    for (unsigned i = 0; i < v->body_count; ++i) v->inertia_factor[i] = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2);
    for (unsigned i = 0; i < v->shaft_count; ++i) {
        double error = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2), compliance = log_uniform(&rng, 1.0 / 3.0, 3.0);
        v->stiffness_factor[i] = internal_shaft(p, &p->shafts[i]) ? compliance : error;
        v->shaft_damping_factor[i] = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2);
        v->lump_fraction[i] = diag_rng_uniform(&rng, -0.3, 0.3);
    }
    for (unsigned i = 0; i < v->friction_count; ++i) v->friction_factor[i] = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2);
    v->rolling_resistance_factor = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2);
    v->aero_drag_factor = 1.0 + diag_rng_uniform(&rng, -0.2, 0.2);
    v->vehicle_mass_factor = 1.0 + diag_rng_uniform(&rng, -0.1, 0.1);
    for (unsigned i = 0; i < v->mesh_count; ++i) v->mesh_damping_ratio[i] = diag_rng_uniform(&rng, 0.04, 0.12);
    v->damping_scale = log_uniform(&rng, 0.7, 1.4);
    v->piston_fill_s = diag_rng_uniform(&rng, 0.001, 0.006);
    v->piston_release_s = diag_rng_uniform(&rng, 0.002, 0.012);
    v->recorder_cutoff_hz = diag_rng_uniform(&rng, 0.6, 1.0) * p->metrics.sensor_cutoff_hz;
    double extra_hz = diag_rng_uniform(&rng, 100.0, 200.0);
    v->extra_filter_hz = (diag_rng_next(&rng) & 1) ? extra_hz : 0.0;
    for (int k = 0; k < DCT_VARIANT_SPEED_COUNT; ++k) v->speed_gain[k] = 1.0 + diag_rng_uniform(&rng, -0.005, 0.005);
    v->torque_report_gain = 1.0 + diag_rng_uniform(&rng, -0.05, 0.05);
    static const double speed_quanta[4] = {0.0, 0.25, 0.5, 1.0}, torque_quanta[3] = {0.0, 0.5, 1.0};
    v->speed_quantum_rpm = speed_quanta[diag_rng_next(&rng) % 4];
    v->torque_quantum_nm = torque_quanta[diag_rng_next(&rng) % 3];
    return DCT_OK;
}

static int body_index(const dct_problem *p, const char *name)
{
    for (unsigned i = 0; i < p->body_count; ++i) {
        if (strcmp(p->bodies[i].name, name) == 0) return (int)i;
    }
    return -1;
}

void dct_plant_variant_apply(const dct_plant_variant *v, dct_problem *p)
{
    for (unsigned i = 0; i < v->body_count && i < p->body_count; ++i) p->bodies[i].inertia_kgm2 *= v->inertia_factor[i];
    for (unsigned i = 0; i < v->shaft_count && i < p->shaft_count; ++i) {
        dct_shaft_def *sh = &p->shafts[i];
        sh->stiffness_nm_per_rad *= v->stiffness_factor[i];
        sh->damping_nms_per_rad *= v->shaft_damping_factor[i];
        // Another lumping of the shaft's own inertia: part of the lighter end moves across.
        int a = body_index(p, sh->from), b = body_index(p, sh->to);
        if (a < 0 || b < 0) continue;
        double moved = v->lump_fraction[i] * fmin(p->bodies[a].inertia_kgm2, p->bodies[b].inertia_kgm2);
        p->bodies[a].inertia_kgm2 -= moved;
        p->bodies[b].inertia_kgm2 += moved;
    }
    for (unsigned i = 0; i < v->mesh_count && i < p->mesh_count; ++i)
        p->meshes[i].damping_ratio = v->mesh_damping_ratio[i];
    for (unsigned i = 0; i < v->friction_count && i < p->friction_count; ++i) {
        // One level factor on the lining: mu_s, mu_k and the gradient scale together, so the two
        // laws keep their shared gradient at zero slip (alpha unchanged).
        for (unsigned s = 0; s < p->frictions[i].stage_count; ++s) {
            dct_friction_stage_def *st = &p->frictions[i].stages[s];
            st->mu_s *= v->friction_factor[i];
            st->mu_k *= v->friction_factor[i];
            st->k_per_mps *= v->friction_factor[i];
        }
    }
    if (p->vehicle) {
        p->vehicle->rolling_resistance_coefficient *= v->rolling_resistance_factor;
        p->vehicle->drag_coefficient *= v->aero_drag_factor;
        p->vehicle->mass_kg *= v->vehicle_mass_factor;
    }
}

void dct_plant_variant_run_options(const dct_plant_variant *v, dct_run_options *opt)
{
    opt->damping_scale = v->damping_scale;
    opt->piston_fill_s = v->piston_fill_s;
    opt->piston_release_s = v->piston_release_s;
}

/// obj[name_i] = values[i] for each named element.
static int named_values(json_t *obj, const char *key, const double *values, unsigned n,
                        const char *(*name)(const dct_problem *, unsigned), const dct_problem *p)
{
    json_t *o = json_object();
    int ok = o != NULL;
    for (unsigned i = 0; i < n && ok; ++i) ok &= dct_json_set(o, name(p, i), dct_json_real(values[i], 10));
    return ok & dct_json_set(obj, key, o);
}

static const char *body_name(const dct_problem *p, unsigned i)
{
    return p->bodies[i].name;
}
static const char *shaft_name(const dct_problem *p, unsigned i)
{
    return p->shafts[i].name;
}
static const char *mesh_name(const dct_problem *p, unsigned i)
{
    return p->meshes[i].name;
}
static const char *friction_name(const dct_problem *p, unsigned i)
{
    return p->frictions[i].name;
}
static const char *speed_name(const dct_problem *p, unsigned i)
{
    (void)p;
    static const char *const names[DCT_VARIANT_SPEED_COUNT] = {"engine_speed_rpm",       "drum_speed_rpm",
                                                               "odd_hub_speed_rpm",      "even_hub_speed_rpm",
                                                               "output_shaft_speed_rpm", "vehicle_speed_kmh"};
    return names[i];
}

json_t *dct_plant_variant_json(const dct_plant_variant *v, const dct_problem *p)
{
    json_t *root = json_object();
    int ok = dct_json_set(root, "mode", dct_json_text("foreign"));
    ok &= dct_json_set(root, "variant_seed",
                       v->seed <= (uint64_t)INT64_MAX ? json_integer((json_int_t)v->seed) : json_real((double)v->seed));
    ok &= named_values(root, "inertia_factor", v->inertia_factor, v->body_count, body_name, p);
    ok &= named_values(root, "stiffness_factor", v->stiffness_factor, v->shaft_count, shaft_name, p);
    ok &= named_values(root, "shaft_damping_factor", v->shaft_damping_factor, v->shaft_count, shaft_name, p);
    ok &= named_values(root, "lump_fraction", v->lump_fraction, v->shaft_count, shaft_name, p);
    ok &= named_values(root, "mesh_damping_ratio", v->mesh_damping_ratio, v->mesh_count, mesh_name, p);
    ok &= named_values(root, "friction_factor", v->friction_factor, v->friction_count, friction_name, p);
    ok &= dct_json_set(root, "rolling_resistance_factor", dct_json_real(v->rolling_resistance_factor, 10));
    ok &= dct_json_set(root, "aero_drag_factor", dct_json_real(v->aero_drag_factor, 10));
    ok &= dct_json_set(root, "vehicle_mass_factor", dct_json_real(v->vehicle_mass_factor, 10));
    ok &= dct_json_set(root, "damping_scale", dct_json_real(v->damping_scale, 10));
    ok &= dct_json_set(root, "piston_fill_s", dct_json_real(v->piston_fill_s, 10));
    ok &= dct_json_set(root, "piston_release_s", dct_json_real(v->piston_release_s, 10));
    ok &= dct_json_set(root, "recorder_cutoff_hz", dct_json_real(v->recorder_cutoff_hz, 10));
    ok &= dct_json_set(root, "extra_filter_hz", dct_json_real(v->extra_filter_hz, 10));
    ok &= named_values(root, "speed_gain", v->speed_gain, DCT_VARIANT_SPEED_COUNT, speed_name, p);
    ok &= dct_json_set(root, "torque_report_gain", dct_json_real(v->torque_report_gain, 10));
    ok &= dct_json_set(root, "speed_quantum_rpm", dct_json_real(v->speed_quantum_rpm, 10));
    ok &= dct_json_set(root, "torque_quantum_nm", dct_json_real(v->torque_quantum_nm, 10));
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}
