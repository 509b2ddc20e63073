// SPDX-License-Identifier: MIT
/// Clutch lining friction: coefficient against sliding speed (paper eq. 10, 11) and
/// its change over the clutch's life (docs/model.md, "Life stages").
#ifndef DCTCAL_FRICTION_H
#define DCTCAL_FRICTION_H

#include <stdbool.h>

#include "dctcal/problem.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// The friction parameters of one life point.
typedef struct dct_friction_params {
    dct_friction_law law;
    double mu_s;          ///< static coefficient (mu at zero slip)
    double k_per_mps;     ///< linear gradient, 1/(m/s)
    double mu_k;          ///< exponential asymptote
    double alpha_s_per_m; ///< exponential decay, s/m
    double peak;          ///< break-away / sliding torque at zero slip, >= 1
    double mu_min;        ///< floor on mu
} dct_friction_params;

/// Parameters of the stage named `stage` (NULL = the first stage). DCT_ERR_REFERENCE
/// when the friction model has no such stage.
dct_status dct_friction_for_stage(const dct_friction_def *def, const char *stage, dct_friction_params *out);

/// Parameters at a life position in km: each stage's values sit at the midpoint of
/// its life range; between midpoints every parameter is interpolated linearly in km,
/// outside the first/last midpoint the end stage's values hold. DCT_ERR_VALUE for a
/// negative or non-finite life.
dct_status dct_friction_for_life(const dct_friction_def *def, double life_km, dct_friction_params *out);

/// The friction of one run's life point: the stage named `stage` when life_km is NAN, else
/// interpolated at life_km (the one resolution the simulator and the calibration share).
/// `out` is zeroed first. Statuses as dct_friction_for_stage and dct_friction_for_life.
dct_status dct_friction_resolve(const dct_friction_def *def, const char *stage, double life_km,
                                dct_friction_params *out);

/// True when eq. (10) with (mu_s, mu_k, alpha) and eq. (11) with k have the same gradient at
/// zero slip, to DCT_FRICTION_GRADIENT_TOLERANCE.
bool dct_friction_gradients_agree(double mu_s, double mu_k, double k_per_mps, double alpha_s_per_m);

/// Friction coefficient at sliding speed v = |w_rel| * R' (m/s, >= 0), floored at mu_min.
/// *dmu_dv (may be NULL) gets the derivative (0 where the floor is active).
double dct_friction_mu(const dct_friction_params *p, double sliding_speed_mps, double *dmu_dv);

#ifdef __cplusplus
}
#endif

#endif
