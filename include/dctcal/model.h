// SPDX-License-Identifier: MIT
/// The compiled, immutable driveline model: a problem file resolved into indexed
/// bodies and elements with derived constants. Algorithms never modify it, so
/// parallel runs share one model and own one simulation each (MuJoCo's model/data split).
#ifndef DCTCAL_MODEL_H
#define DCTCAL_MODEL_H

#include <stdbool.h>

#include "dctcal/friction.h"
#include "dctcal/mesh.h"
#include "dctcal/problem.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DCT_NAME_MAX 64

typedef struct dct_model_body {
    char name[DCT_NAME_MAX];
    double inertia_kgm2;        ///< including the vehicle's m*r^2 on the load body
    double mass_kg;             ///< bearing mass, 0 = none
    double bearing_stiffness_n_per_m;
    double bearing_damping_ns_per_m;
    double initial_speed_radps;
} dct_model_body;

typedef struct dct_model_shaft {
    char name[DCT_NAME_MAX];
    int a, b;
    double stiffness_nm_per_rad, damping_nms_per_rad;
} dct_model_shaft;

typedef struct dct_model_clutch {
    char name[DCT_NAME_MAX];
    int a, b;                   ///< slip w_rel = w_b - w_a; +tau on a, -tau on b
    dct_actuation_kind actuation;
    double arm_m;               ///< torque per newton of clamp force: R*z (eq. 9) or cgeo
    double sliding_radius_m;    ///< R' of eq. (10-11): v = |w_rel| * R'
    double piston_area_m2;
    double kiss_point_bar;
    double max_line_pressure_bar;
    double max_normal_force_n;
    dct_signal_def force_signal;
    double lock_tolerance_radps;
    int friction;               ///< index into problem->frictions
} dct_model_clutch;

typedef struct dct_model_mesh {
    char name[DCT_NAME_MAX];
    int a, b;                   ///< driver, driven
    double radius_a_m, radius_b_m; ///< base-circle radii: lever arms along the line of action
    double teeth_a, teeth_b;
    dct_mesh_stiffness stiffness;
    double damping_ns_per_m;    ///< c of eq. (24), from the mean stiffness and the torsional equivalent mass
    dct_mesh_te te;             ///< static transmission error (eq. 28), Cartesian form
    double sin_phi, cos_phi;    ///< line-of-action direction in the bearing x/y plane
} dct_model_mesh;

typedef struct dct_model {
    const dct_problem *problem; ///< borrowed: must outlive the model
    int body_count, shaft_count, clutch_count, mesh_count;
    dct_model_body *bodies;
    dct_model_shaft *shafts;
    dct_model_clutch *clutches;
    dct_model_mesh *meshes;
    int engine_body;            ///< -1 without an engine
    int vehicle_body;           ///< -1 without a vehicle
    int off_going_clutch;       ///< -1 without a shift
    int on_coming_clutch;       ///< -1 without a shift
    double old_gear_ratio;      ///< engine speed / wheel speed through the off-going path (kinematic)
    double new_gear_ratio;      ///< through the on-coming path
} dct_model;

/// Compiles a validated problem. The problem is borrowed and must outlive the model.
/// On failure returns NULL and writes a message to `err` (may be NULL).
dct_model *dct_model_create(const dct_problem *problem, char *err, size_t err_size);
/// Frees a model. Accepts NULL.
void dct_model_destroy(dct_model *model);

/// Index of the clutch named `name`, or `fallback` when there is none.
int dct_model_clutch_by_name(const dct_model *model, const char *name, int fallback);

/// The body most meshes drive (the DCT's differential ring, the "output shaft" of a
/// recording); the vehicle body when no body is driven by two meshes.
int dct_model_output_body(const dct_model *model);

#ifdef __cplusplus
}
#endif

#endif
