// SPDX-License-Identifier: MIT
// Clutch lining friction coefficient (paper eq. 10, 11) and its life-stage law.
// The interpolation in life is dctcal's: the paper gives three discrete stages
// (Fig. 18d, 19b); see docs/mesh-and-friction.md.
#include "dctcal/friction.h"

#include <assert.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

static double stage_midpoint_km(const dct_friction_stage_def *stage)
{
    return 0.5 * (stage->life_start_km + stage->life_end_km);
}

static void params_from_stage(const dct_friction_def *def, const dct_friction_stage_def *stage,
                              dct_friction_params *out)
{
    out->law = def->law;
    out->mu_s = stage->mu_s;
    out->k_per_mps = stage->k_per_mps;
    out->mu_k = stage->mu_k;
    out->alpha_s_per_m = stage->alpha_s_per_m;
    out->peak = def->peak;
    out->mu_min = def->mu_min;
}

dct_status dct_friction_for_stage(const dct_friction_def *def, const char *stage, dct_friction_params *out)
{
    assert(def != NULL && out != NULL);
    if (def->stage_count == 0 || def->stages == NULL) {
        return DCT_ERR_REFERENCE; // no stage at all, so none by that name
    }
    if (stage == NULL) {
        params_from_stage(def, &def->stages[0], out);
        return DCT_OK;
    }
    for (unsigned i = 0; i < def->stage_count; ++i) {
        if (def->stages[i].name != NULL && strcmp(def->stages[i].name, stage) == 0) {
            params_from_stage(def, &def->stages[i], out);
            return DCT_OK;
        }
    }
    return DCT_ERR_REFERENCE;
}

dct_status dct_friction_for_life(const dct_friction_def *def, double life_km, dct_friction_params *out)
{
    assert(def != NULL && out != NULL);
    if (!isfinite(life_km) || life_km < 0.0) {
        return DCT_ERR_VALUE;
    }
    if (def->stage_count == 0 || def->stages == NULL) {
        return DCT_ERR_VALUE;
    }
    // Neighbours by midpoint, found by one scan (no sort, no allocation; the stages
    // need not be listed in order): lo = largest midpoint <= life, hi = smallest
    // midpoint > life; first/last = the extreme midpoints, for the clamp. There is at
    // least one stage (checked above), so first/last start at stage 0, which is
    // what the scan's first iteration would pick anyway.
    const dct_friction_stage_def *lo = NULL, *hi = NULL;
    const dct_friction_stage_def *first = &def->stages[0], *last = &def->stages[0];
    for (unsigned i = 0; i < def->stage_count; ++i) {
        const dct_friction_stage_def *s = &def->stages[i];
        const double mid = stage_midpoint_km(s);
        if (mid < stage_midpoint_km(first)) {
            first = s;
        }
        if (mid > stage_midpoint_km(last)) {
            last = s;
        }
        if (mid <= life_km && (lo == NULL || mid > stage_midpoint_km(lo))) {
            lo = s;
        }
        if (mid > life_km && (hi == NULL || mid < stage_midpoint_km(hi))) {
            hi = s;
        }
    }
    if (lo == NULL) { // before the first midpoint
        params_from_stage(def, first, out);
        return DCT_OK;
    }
    if (hi == NULL) { // at or after the last midpoint
        params_from_stage(def, last, out);
        return DCT_OK;
    }
    const double mid_lo = stage_midpoint_km(lo), mid_hi = stage_midpoint_km(hi);
    const double t = (life_km - mid_lo) / (mid_hi - mid_lo); // in [0, 1), mid_hi > mid_lo
    // a + t (b - a): exactly a at a midpoint.
    out->law = def->law;
    out->mu_s = lo->mu_s + t * (hi->mu_s - lo->mu_s);
    out->k_per_mps = lo->k_per_mps + t * (hi->k_per_mps - lo->k_per_mps);
    out->mu_k = lo->mu_k + t * (hi->mu_k - lo->mu_k);
    out->alpha_s_per_m = lo->alpha_s_per_m + t * (hi->alpha_s_per_m - lo->alpha_s_per_m);
    // One gradient, two shapes (docs/mesh-and-friction.md): when both stages give eq. (10)
    // and eq. (11) the same gradient at zero slip (the loader's rule), the interpolated
    // point keeps that property: alpha follows from the interpolated k, mu_s and mu_k.
    if (dct_friction_gradients_agree(lo->mu_s, lo->mu_k, lo->k_per_mps, lo->alpha_s_per_m) &&
        dct_friction_gradients_agree(hi->mu_s, hi->mu_k, hi->k_per_mps, hi->alpha_s_per_m) && out->mu_s > out->mu_k) {
        out->alpha_s_per_m = -out->k_per_mps / (out->mu_s - out->mu_k);
    }
    out->peak = def->peak;
    out->mu_min = def->mu_min;
    return DCT_OK;
}

bool dct_friction_gradients_agree(double mu_s, double mu_k, double k_per_mps, double alpha_s_per_m)
{
    return fabs(-alpha_s_per_m * (mu_s - mu_k) - k_per_mps) <= DCT_FRICTION_GRADIENT_TOLERANCE;
}

double dct_friction_mu(const dct_friction_params *p, double sliding_speed_mps, double *dmu_dv)
{
    assert(!(sliding_speed_mps < 0.0)); // the caller passes |w_rel| * R'
    const double v = sliding_speed_mps;
    double mu, slope;
    switch (p->law) {
    case DCT_FRICTION_LINEAR: // eq. (11)
        mu = p->mu_s + p->k_per_mps * v;
        slope = p->k_per_mps;
        break;
    case DCT_FRICTION_EXPONENTIAL: { // eq. (10); sgn() there makes the argument |v|
        const double decay = exp(-p->alpha_s_per_m * v);
        mu = p->mu_k + (p->mu_s - p->mu_k) * decay;
        slope = -p->alpha_s_per_m * (p->mu_s - p->mu_k) * decay;
        break;
    }
    case DCT_FRICTION_CONSTANT:
    case DCT_FRICTION_LAW_COUNT:
    default:
        assert(p->law == DCT_FRICTION_CONSTANT);
        mu = p->mu_s;
        slope = 0.0;
        break;
    }
    // dctcal's floor (not in the paper): a steep negative gradient at high slip would
    // otherwise drive mu to zero or below.
    if (mu < p->mu_min) {
        mu = p->mu_min;
        slope = 0.0;
    }
    if (dmu_dv != NULL) {
        *dmu_dv = slope;
    }
    return mu;
}

dct_status dct_friction_resolve(const dct_friction_def *def, const char *stage, double life_km,
                                dct_friction_params *out)
{
    memset(out, 0, sizeof *out);
    return isnan(life_km) ? dct_friction_for_stage(def, stage, out) : dct_friction_for_life(def, life_km, out);
}
