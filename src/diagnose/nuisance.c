// SPDX-License-Identifier: MIT
/// The diagnosis's nuisance parameters (docs/diagnose.md "Nuisance parameters"): the plant
/// values every real model has slightly wrong, fitted before any effect is named. Each is a
/// factor in [1/h, h] around the nominal problem; the plant ones are realised by compiling the
/// problem with the factor applied (a model is cheap to compile), the others by the replay.
#include "diagnose/nuisance.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/model.h"

static const diag_nuisance_info table[DIAG_NUISANCE_COUNT] = {
    {"engine_inertia", "the engine body's inertia (flywheel, crank train)", 1.15, true},
    {"transmission_inertia", "every body between the engine and the wheels (drum, hubs, gears, differential)", 1.2,
     true},
    {"vehicle_mass", "the vehicle's mass (occupants, load)", 1.07, true},
    {"damper_stiffness", "the torsional damper's stiffness (the shafts at the engine body)", 1.25, true},
    {"driveline_stiffness", "every other shaft's stiffness (input, transfer and half shafts)", 1.25, true},
    {"damping", "every damping coefficient (shafts, meshes, bearings)", 2.0, false},
    {"friction_level", "both clutches' friction coefficient, static and sliding", 1.15, true},
    {"friction_drop", "the fall from static to sliding friction and with it the gradient at lock-up", 4.0, true},
    {"friction_decay", "how slowly the fall fades with slip: 10 turns the exponential law into the linear one", 10.0,
     true},
    {"engine_torque", "the engine torque the recording reports (the controller's estimate)", 1.08, false},
    {"road_load", "rolling resistance and aerodynamic drag", 1.5, true},
    {"vehicle_speed_gain", "the vehicle-speed reading (rolling radius)", 1.03, false},
};

const diag_nuisance_info *diag_nuisance_at(int i)
{
    return i >= 0 && i < DIAG_NUISANCE_COUNT ? &table[i] : NULL;
}

double diag_nuisance_factor(int i, double u)
{
    return exp(u * log(table[i].max_factor));
}

bool diag_nuisance_needs_model(const double u[DIAG_NUISANCE_COUNT])
{
    for (int i = 0; i < DIAG_NUISANCE_COUNT; ++i) {
        if (table[i].needs_model && u[i] != 0.0) return true;
    }
    return false;
}

void diag_nuisance_adjust(const double u[DIAG_NUISANCE_COUNT], double nominal_damping_scale, diag_run_adjust *out)
{
    out->engine_torque_scale = diag_nuisance_factor(DIAG_NU_ENGINE_TORQUE, u[DIAG_NU_ENGINE_TORQUE]);
    out->damping_scale = nominal_damping_scale * diag_nuisance_factor(DIAG_NU_DAMPING, u[DIAG_NU_DAMPING]);
    out->vehicle_speed_gain = diag_nuisance_factor(DIAG_NU_VEHICLE_SPEED_GAIN, u[DIAG_NU_VEHICLE_SPEED_GAIN]);
    out->stage = NULL;
}

void diag_nuisance_stage(const dct_friction_stage_def *nominal, double level, double drop, double decay,
                         dct_friction_stage_def *out)
{
    // Level scales both coefficients (and so the gradient); drop scales their difference and
    // the gradient with it; decay divides the exponential law's alpha and multiplies the
    // difference, so the gradient at lock-up k = -alpha (mu_s - mu_k) is kept while the fall
    // fades over a wider slip range (the linear law eq. 11 in the limit).
    double mu_s = nominal->mu_s, mu_k = nominal->mu_k, k = nominal->k_per_mps, alpha = nominal->alpha_s_per_m;
    *out = *nominal;
    out->mu_s = level * mu_s;
    out->mu_k = level * (mu_s - drop * decay * (mu_s - mu_k));
    out->k_per_mps = level * drop * k;
    out->alpha_s_per_m = alpha / decay;
}

/// The problem values the plant factors change, kept to restore them exactly.
typedef struct snapshot {
    double *inertia, *stiffness, *mu_s, *mu_k, *k, *alpha;
    double mass, rolling, drag;
} snapshot;

static size_t stage_total(const dct_problem *p)
{
    size_t n = 0;
    for (unsigned i = 0; i < p->friction_count; ++i) n += p->frictions[i].stage_count;
    return n;
}

static void snapshot_free(snapshot *s)
{
    free(s->inertia);
    free(s->stiffness);
    free(s->mu_s);
    free(s->mu_k);
    free(s->k);
    free(s->alpha);
}

static bool snapshot_take(const dct_problem *p, snapshot *s)
{
    size_t ns = stage_total(p);
    memset(s, 0, sizeof *s);
    s->inertia = malloc((p->body_count + 1) * sizeof(double));
    s->stiffness = malloc((p->shaft_count + 1) * sizeof(double));
    s->mu_s = malloc((ns + 1) * sizeof(double));
    s->mu_k = malloc((ns + 1) * sizeof(double));
    s->k = malloc((ns + 1) * sizeof(double));
    s->alpha = malloc((ns + 1) * sizeof(double));
    if (!s->inertia || !s->stiffness || !s->mu_s || !s->mu_k || !s->k || !s->alpha) {
        snapshot_free(s);
        return false;
    }
    for (unsigned i = 0; i < p->body_count; ++i) s->inertia[i] = p->bodies[i].inertia_kgm2;
    for (unsigned i = 0; i < p->shaft_count; ++i) s->stiffness[i] = p->shafts[i].stiffness_nm_per_rad;
    size_t n = 0;
    for (unsigned i = 0; i < p->friction_count; ++i) {
        for (unsigned j = 0; j < p->frictions[i].stage_count; ++j, ++n) {
            s->mu_s[n] = p->frictions[i].stages[j].mu_s;
            s->mu_k[n] = p->frictions[i].stages[j].mu_k;
            s->k[n] = p->frictions[i].stages[j].k_per_mps;
            s->alpha[n] = p->frictions[i].stages[j].alpha_s_per_m;
        }
    }
    if (p->vehicle) {
        s->mass = p->vehicle->mass_kg;
        s->rolling = p->vehicle->rolling_resistance_coefficient;
        s->drag = p->vehicle->drag_coefficient;
    }
    return true;
}

static void restore(dct_problem *p, const snapshot *s)
{
    for (unsigned i = 0; i < p->body_count; ++i) p->bodies[i].inertia_kgm2 = s->inertia[i];
    for (unsigned i = 0; i < p->shaft_count; ++i) p->shafts[i].stiffness_nm_per_rad = s->stiffness[i];
    size_t n = 0;
    for (unsigned i = 0; i < p->friction_count; ++i) {
        for (unsigned j = 0; j < p->frictions[i].stage_count; ++j, ++n) {
            p->frictions[i].stages[j].mu_s = s->mu_s[n];
            p->frictions[i].stages[j].mu_k = s->mu_k[n];
            p->frictions[i].stages[j].k_per_mps = s->k[n];
            p->frictions[i].stages[j].alpha_s_per_m = s->alpha[n];
        }
    }
    if (p->vehicle) {
        p->vehicle->mass_kg = s->mass;
        p->vehicle->rolling_resistance_coefficient = s->rolling;
        p->vehicle->drag_coefficient = s->drag;
    }
}

/// Sets the problem's values to the snapshot's times the factors f (all 1: the snapshot).
static void apply(dct_problem *p, const snapshot *s, const char *engine_body, const double f[DIAG_NUISANCE_COUNT])
{
    const char *wheels = p->vehicle ? p->vehicle->body : "";
    for (unsigned i = 0; i < p->body_count; ++i) {
        bool engine = strcmp(p->bodies[i].name, engine_body) == 0;
        bool vehicle = strcmp(p->bodies[i].name, wheels) == 0;
        double k = engine ? f[DIAG_NU_ENGINE_INERTIA] : vehicle ? 1.0 : f[DIAG_NU_TRANSMISSION_INERTIA];
        p->bodies[i].inertia_kgm2 = s->inertia[i] * k;
    }
    for (unsigned i = 0; i < p->shaft_count; ++i) {
        const dct_shaft_def *sh = &p->shafts[i];
        bool damper = strcmp(sh->from, engine_body) == 0 || strcmp(sh->to, engine_body) == 0;
        p->shafts[i].stiffness_nm_per_rad =
            s->stiffness[i] * (damper ? f[DIAG_NU_DAMPER_STIFFNESS] : f[DIAG_NU_DRIVELINE_STIFFNESS]);
    }
    double level = f[DIAG_NU_FRICTION_LEVEL], drop = f[DIAG_NU_FRICTION_DROP], decay = f[DIAG_NU_FRICTION_DECAY];
    size_t n = 0;
    for (unsigned i = 0; i < p->friction_count; ++i) {
        for (unsigned j = 0; j < p->frictions[i].stage_count; ++j, ++n) {
            dct_friction_stage_def nominal = p->frictions[i].stages[j];
            nominal.mu_s = s->mu_s[n];
            nominal.mu_k = s->mu_k[n];
            nominal.k_per_mps = s->k[n];
            nominal.alpha_s_per_m = s->alpha[n];
            diag_nuisance_stage(&nominal, level, drop, decay, &p->frictions[i].stages[j]);
        }
    }
    if (p->vehicle) {
        p->vehicle->mass_kg = s->mass * f[DIAG_NU_VEHICLE_MASS];
        p->vehicle->rolling_resistance_coefficient = s->rolling * f[DIAG_NU_ROAD_LOAD];
        p->vehicle->drag_coefficient = s->drag * f[DIAG_NU_ROAD_LOAD];
    }
}

dct_model *diag_nuisance_model(dct_problem *problem, const dct_model *nominal, const double u[DIAG_NUISANCE_COUNT],
                               char *err, size_t err_size)
{
    static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    double f[DIAG_NUISANCE_COUNT];
    for (int i = 0; i < DIAG_NUISANCE_COUNT; ++i) f[i] = diag_nuisance_factor(i, u[i]);
    char engine[DCT_NAME_MAX];
    snprintf(engine, sizeof engine, "%s", nominal->engine_body >= 0 ? nominal->bodies[nominal->engine_body].name : "");
    // The problem is shared by the fitting threads: it is changed and restored under the lock,
    // and the model copies what it needs, so no thread sees a half-scaled problem.
    pthread_mutex_lock(&lock);
    snapshot snap;
    dct_model *m = NULL;
    if (snapshot_take(problem, &snap)) {
        apply(problem, &snap, engine, f);
        m = dct_model_create(problem, err, err_size);
        restore(problem, &snap); // every value back to the loaded one, bit for bit
        snapshot_free(&snap);
    } else {
        snprintf(err, err_size, "out of memory");
    }
    pthread_mutex_unlock(&lock);
    return m;
}
