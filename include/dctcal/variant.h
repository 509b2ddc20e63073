// SPDX-License-Identifier: MIT
/// A foreign plant for the blind check (docs/blindtest.md): a structurally different, healthy
/// variant of the problem's vehicle, drawn from a seed. It differs from the nominal model in its
/// parameters (up to ±20 %), its damping model, its lumping and shaft compliance, its piston path
/// and its sensors, and in nothing the effect library (the diagnosis's candidates) holds.
#ifndef DCTCAL_VARIANT_H
#define DCTCAL_VARIANT_H

#include <stdint.h>

#include "dctcal/problem.h"
#include "dctcal/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Which plant makes synthetic measurements.
typedef enum dct_plant_mode {
    DCT_PLANT_OWN,     ///< dctcal's own plant (optionally perturbed ±f in inertias and stiffnesses)
    DCT_PLANT_FOREIGN, ///< a foreign variant per case (dct_plant_variant)
    DCT_PLANT_MODE_COUNT
} dct_plant_mode;

/// "own" / "foreign" (static storage; "" for COUNT).
const char *dct_plant_mode_name(dct_plant_mode mode);
/// The mode named `name`, or DCT_PLANT_MODE_COUNT.
dct_plant_mode dct_plant_mode_parse(const char *name);

/// Speed channels of the recording that carry a sensor gain, in the measured format's order.
typedef enum dct_variant_speed {
    DCT_VARIANT_ENGINE,
    DCT_VARIANT_DRUM,
    DCT_VARIANT_ODD_HUB,
    DCT_VARIANT_EVEN_HUB,
    DCT_VARIANT_OUTPUT_SHAFT,
    DCT_VARIANT_VEHICLE_SPEED,
    DCT_VARIANT_SPEED_COUNT
} dct_variant_speed;

/// Every value a variant changes. A factor of 1 (and an off value 0) is the nominal plant; see
/// dct_plant_variant_identity. Arrays follow the problem's order of bodies, shafts, meshes and
/// frictions. The ranges are those dct_plant_variant_draw draws from (docs/blindtest.md).
typedef struct dct_plant_variant {
    uint64_t seed; ///< the variant seed it was drawn from (0 for a hand-made variant)
    unsigned body_count, shaft_count, mesh_count, friction_count;
    /* parameters */
    double inertia_factor[DCT_PROBLEM_MAX_BODIES];       ///< 1 + U(-0.2, 0.2), per body
    double stiffness_factor[DCT_PROBLEM_MAX_BODIES];     ///< per shaft: 1 + U(-0.2, 0.2); a transmission-internal
                                                         ///< shaft log-uniform in [1/3, 3] (compliance, below)
    double shaft_damping_factor[DCT_PROBLEM_MAX_BODIES]; ///< per shaft, 1 + U(-0.2, 0.2), drawn apart from k
    double friction_factor[8];        ///< per friction: mu_s, mu_k and k of every stage, 1 + U(-0.2, 0.2)
    double rolling_resistance_factor; ///< 1 + U(-0.2, 0.2)
    double aero_drag_factor;          ///< C_D, 1 + U(-0.2, 0.2)
    double vehicle_mass_factor;       ///< 1 + U(-0.1, 0.1) (load)
    /* damping model */
    double mesh_damping_ratio[DCT_PROBLEM_MAX_MESHES]; ///< zeta_g per mesh, U(0.04, 0.12) (nominal 0.07)
    double damping_scale;                              ///< run option damping_scale, log-uniform [0.7, 1.4]
    /* lumping: a fraction of the lighter end's inertia moved across each shaft */
    double lump_fraction[DCT_PROBLEM_MAX_BODIES]; ///< per shaft, U(-0.3, 0.3) x min(J_from, J_to) moved from
                                                  ///< `from` to `to` (negative: back); total inertia kept
    /* actuator: the piston path the replay does not see (run options piston_fill_s/_release_s) */
    double piston_fill_s;    ///< U(0.001, 0.006) s
    double piston_release_s; ///< U(0.002, 0.012) s
    /* sensors */
    double recorder_cutoff_hz; ///< the recorder's 2nd-order anti-alias cutoff, U(0.6, 1.0) x metrics.sensor_cutoff_hz
    double extra_filter_hz;    ///< a further 1st-order digital stage on the speeds (order 3), 0 = none (half
                               ///< the variants); U(100, 200) Hz, at most 0.4 x the sample rate
    double speed_gain[DCT_VARIANT_SPEED_COUNT]; ///< 1 + U(-0.005, 0.005) per speed channel
    double torque_report_gain;                  ///< the engine's reported torque / its torque, 1 + U(-0.05, 0.05)
    double speed_quantum_rpm;                   ///< speed resolution, one of 0 (none), 0.25, 0.5, 1 rpm
    double torque_quantum_nm;                   ///< bus torque resolution, one of 0 (none), 0.5, 1 N m
} dct_plant_variant;

/// The nominal plant as a variant: every factor 1, every switch off, the problem's mesh damping
/// ratios and recorder cutoff. The starting point of a hand-made variant (tests).
void dct_plant_variant_identity(const dct_problem *p, dct_plant_variant *v);

/// Draws variant `seed` of problem p (the same seed and problem give the same variant on every
/// platform). DCT_ERR_VALUE when the problem has more frictions than a variant holds.
dct_status dct_plant_variant_draw(const dct_problem *p, uint64_t seed, dct_plant_variant *v);

/// Applies the variant's plant values to p (inertias, lumping, shafts, meshes, frictions, vehicle).
/// The variant must have been made for a problem of p's layout (its counts).
void dct_plant_variant_apply(const dct_plant_variant *v, dct_problem *p);

/// Sets the run options the variant changes: damping_scale, piston_fill_s and piston_release_s.
void dct_plant_variant_run_options(const dct_plant_variant *v, dct_run_options *opt);

#ifdef __cplusplus
}
#endif

#endif
