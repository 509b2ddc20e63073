// SPDX-License-Identifier: MIT
/// The diagnosis's nuisance parameters (docs/diagnose.md "Nuisance parameters"): plant values
/// every model has slightly wrong. Each is a factor exp(u ln h) of its nominal value, u in
/// [-1, 1] (u = 0 the problem's value, the bounds 1/h and h).
#ifndef DCTCAL_DIAG_NUISANCE_H
#define DCTCAL_DIAG_NUISANCE_H

#include <pthread.h>
#include <stdbool.h>
#include <stddef.h>

#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "diagnose/diag_impl.h"

enum {
    DIAG_NU_ENGINE_INERTIA,
    DIAG_NU_TRANSMISSION_INERTIA,
    DIAG_NU_VEHICLE_MASS,
    DIAG_NU_DAMPER_STIFFNESS,
    DIAG_NU_DRIVELINE_STIFFNESS,
    DIAG_NU_DAMPING,
    DIAG_NU_FRICTION_LEVEL,
    DIAG_NU_FRICTION_DROP,
    DIAG_NU_FRICTION_DECAY,
    DIAG_NU_ENGINE_TORQUE,
    DIAG_NU_ROAD_LOAD,
    DIAG_NU_VEHICLE_SPEED_GAIN,
    DIAG_NUISANCE_COUNT
};

typedef struct diag_nuisance_info {
    const char *key;   ///< e.g. "engine_inertia" (diagnosis.json)
    const char *what;  ///< what it scales
    double max_factor; ///< h: the factor lies in [1/h, h]
    bool needs_model;  ///< realised by compiling the problem with it (else by the replay)
} diag_nuisance_info;

const diag_nuisance_info *diag_nuisance_at(int i);
/// Factor of parameter i at normalised value u.
double diag_nuisance_factor(int i, double u);
/// True when some parameter that needs a compiled model is off nominal.
bool diag_nuisance_needs_model(const double u[DIAG_NUISANCE_COUNT]);
/// The replay's share of u (engine torque, damping on top of nominal_damping_scale, speed gain).
void diag_nuisance_adjust(const double u[DIAG_NUISANCE_COUNT], double nominal_damping_scale, diag_run_adjust *out);
/// A life stage's values with the friction factors (level, drop, decay) applied to nominal's.
void diag_nuisance_stage(const dct_friction_stage_def *nominal, double level, double drop, double decay,
                         dct_friction_stage_def *out);
/// The model of `problem` with the plant factors of u applied (the problem is changed and
/// restored under one process-wide lock, so threads may share it as long as nothing else
/// writes it); NULL with a message in err when it does not compile.
dct_model *diag_nuisance_model(dct_problem *problem, const dct_model *nominal, const double u[DIAG_NUISANCE_COUNT],
                               char *err, size_t err_size);

#endif
