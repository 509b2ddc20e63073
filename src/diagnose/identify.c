// SPDX-License-Identifier: MIT
/// The friction state from measured shifts (docs/identify.md): the diagnosis's nuisance-only
/// fit, started from the life stage whose coarse look fits best, gives the friction factors
/// and their covariance; the on-coming clutch's static coefficient and gradient at lock-up
/// follow with intervals, and the static coefficient is placed on the friction's life law.
#include "dctcal/identify.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/friction.h"
#include "diagnose/hypotheses.h"
#include "diagnose/nuisance.h"

#define Z95         1.959963985 ///< two-sided 95 % normal quantile
#define CHI2_1_95   3.841458821 ///< chi-square quantile, 1 degree of freedom, 0.95
#define LIFE_STEPS  6000        ///< the life law is read at this many steps over its range
#define FACTOR_STEP 1e-4        ///< central-difference step of the state in normalised factor units

static const int friction_factor[3] = {DIAG_NU_FRICTION_LEVEL, DIAG_NU_FRICTION_DROP, DIAG_NU_FRICTION_DECAY};

/// The friction parameters of `stage` of fd with the friction factors of u applied.
static dct_status state_at(const dct_friction_def *fd, const char *stage, const double u[DIAG_NUISANCE_COUNT],
                           dct_friction_params *out)
{
    for (unsigned s = 0; s < fd->stage_count; ++s) {
        if (strcmp(fd->stages[s].name, stage) != 0) continue;
        dct_friction_stage_def one;
        diag_nuisance_stage(&fd->stages[s], diag_nuisance_factor(DIAG_NU_FRICTION_LEVEL, u[DIAG_NU_FRICTION_LEVEL]),
                            diag_nuisance_factor(DIAG_NU_FRICTION_DROP, u[DIAG_NU_FRICTION_DROP]),
                            diag_nuisance_factor(DIAG_NU_FRICTION_DECAY, u[DIAG_NU_FRICTION_DECAY]), &one);
        dct_friction_def tmp = *fd;
        tmp.stages = &one;
        tmp.stage_count = 1;
        return dct_friction_for_stage(&tmp, stage, out);
    }
    return DCT_ERR_REFERENCE;
}

/// mu_s and the gradient at lock-up (dmu/dv just above zero slip) of a parameter set.
static void lockup(const dct_friction_params *p, double *mu_s, double *gradient)
{
    *mu_s = p->mu_s;
    dct_friction_mu(p, 0.0, gradient);
}

/// The span of (mu_s, gradient) the friction factors' documented ranges allow at `stage`
/// (every factor at -1, 0 or 1): an interval wider than it says the data do not constrain
/// that quantity beyond what the ranges already do.
static void documented_span(const dct_friction_def *fd, const char *stage, double lo[2], double hi[2])
{
    lo[0] = lo[1] = HUGE_VAL;
    hi[0] = hi[1] = -HUGE_VAL;
    double u[DIAG_NUISANCE_COUNT] = {0};
    for (int c = 0; c < 27; ++c) {
        u[friction_factor[0]] = (double)(c % 3 - 1);
        u[friction_factor[1]] = (double)(c / 3 % 3 - 1);
        u[friction_factor[2]] = (double)(c / 9 - 1);
        dct_friction_params p;
        if (state_at(fd, stage, u, &p) != DCT_OK) continue;
        double v[2];
        lockup(&p, &v[0], &v[1]);
        for (int k = 0; k < 2; ++k) {
            lo[k] = fmin(lo[k], v[k]);
            hi[k] = fmax(hi[k], v[k]);
        }
    }
}

/// The state's value, its standard deviation by the delta method over the three friction
/// factors (held ones contribute nothing: they have no interval), and its jackknife standard
/// deviation over the cross-validation folds (0 with one shift).
static void state_moments(const dct_friction_def *fd, const char *stage, const diag_state_fit *fit, double value[2],
                          double sd[2], double scatter[2])
{
    scatter[0] = scatter[1] = 0.0;
    dct_friction_params p;
    state_at(fd, stage, fit->u, &p);
    lockup(&p, &value[0], &value[1]);
    double g[2][3];
    for (int a = 0; a < 3; ++a) {
        double up[DIAG_NUISANCE_COUNT], dn[DIAG_NUISANCE_COUNT], vp[2], vd[2];
        memcpy(up, fit->u, sizeof up);
        memcpy(dn, fit->u, sizeof dn);
        up[friction_factor[a]] += FACTOR_STEP;
        dn[friction_factor[a]] -= FACTOR_STEP;
        state_at(fd, stage, up, &p);
        lockup(&p, &vp[0], &vp[1]);
        state_at(fd, stage, dn, &p);
        lockup(&p, &vd[0], &vd[1]);
        for (int k = 0; k < 2; ++k) g[k][a] = (vp[k] - vd[k]) / (2.0 * FACTOR_STEP);
    }
    for (int k = 0; k < 2; ++k) { // the wider of the curvature and the cluster-robust covariance
        double var = 0.0, var_cluster = 0.0;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                var += g[k][a] * fit->cov[friction_factor[a]][friction_factor[b]] * g[k][b];
                var_cluster += g[k][a] * fit->cov_cluster[friction_factor[a]][friction_factor[b]] * g[k][b];
            }
        sd[k] = sqrt(fmax(fmax(var, var_cluster), 0.0));
    }
    // The jackknife over the folds: the scatter of the estimate over the operating points,
    // which the curvature misses when the model's form is off (docs/identify.md).
    double mean[2] = {0.0, 0.0}, theta[DCT_DIAG_MAX_FOLDS][2];
    size_t nf = fit->fold_count;
    for (size_t f = 0; f < nf; ++f) {
        state_at(fd, stage, fit->fold_u[f], &p);
        lockup(&p, &theta[f][0], &theta[f][1]);
        for (int k = 0; k < 2; ++k) mean[k] += theta[f][k] / (double)nf;
    }
    for (int k = 0; k < 2 && nf >= 2; ++k) {
        double ss = 0.0;
        for (size_t f = 0; f < nf; ++f) ss += (theta[f][k] - mean[k]) * (theta[f][k] - mean[k]);
        scatter[k] = sqrt((double)(nf - 1) / (double)nf * ss);
    }
}

static double life_max_km(const dct_friction_def *fd)
{
    double m = 0.0;
    for (unsigned s = 0; s < fd->stage_count; ++s) m = fmax(m, fd->stages[s].life_end_km);
    return m;
}

static double law_mu_s(const dct_friction_def *fd, double life_km)
{
    dct_friction_params p;
    return dct_friction_for_life(fd, life_km, &p) == DCT_OK ? p.mu_s : NAN;
}

/// Places mu_s (interval [lo, hi]) on the life law: the life is the middle of the span where
/// the law comes nearest to mu_s (a plateau holds a span), the interval every life whose
/// law value lies in [lo, hi] (the nearest span when none does).
static void place_on_life(const dct_friction_def *fd, double mu_s, double lo, double hi, dct_identify_report *out)
{
    double top = life_max_km(fd), step = top / LIFE_STEPS, best = INFINITY, law_lo = INFINITY, law_hi = -INFINITY;
    double near_from = 0.0, near_to = 0.0, in_from = NAN, in_to = NAN;
    for (int i = 0; i <= LIFE_STEPS; ++i) {
        double L = step * i, m = law_mu_s(fd, L), d = fabs(m - mu_s);
        law_lo = fmin(law_lo, m);
        law_hi = fmax(law_hi, m);
        if (d < best - 1e-15) {
            best = d;
            near_from = near_to = L;
        } else if (d <= best + 1e-15) {
            near_to = L;
        }
        if (m >= lo && m <= hi) {
            if (isnan(in_from)) in_from = L;
            in_to = L;
        }
    }
    out->life_km = 0.5 * (near_from + near_to);
    out->life_low_km = isnan(in_from) ? near_from : fmin(in_from, near_from);
    out->life_high_km = isnan(in_to) ? near_to : fmax(in_to, near_to);
    out->beyond = lo > law_hi ? 1 : hi < law_lo ? -1 : 0;
    for (unsigned s = 0; s < fd->stage_count; ++s) {
        const dct_friction_stage_def *st = &fd->stages[s];
        bool last = st->life_end_km >= top;
        if (out->life_km >= st->life_start_km && (out->life_km < st->life_end_km || last)) {
            snprintf(out->stage, sizeof out->stage, "%s", st->name);
        }
    }
    dct_friction_params p;
    if (dct_friction_for_life(fd, out->life_km, &p) == DCT_OK) dct_friction_mu(&p, 0.0, &out->law_gradient_per_mps);
}

/// What the sidecars say: their common stage and whether its life range meets the interval.
static void given_stage(const dct_friction_def *fd, dct_measured *const *shifts, size_t n, dct_identify_report *out)
{
    out->given_agrees = -1;
    out->given_stage[0] = '\0';
    for (size_t i = 0; i < n; ++i) {
        if (!shifts[i]->stage || (i > 0 && (!shifts[0]->stage || strcmp(shifts[i]->stage, shifts[0]->stage) != 0)))
            return;
    }
    snprintf(out->given_stage, sizeof out->given_stage, "%s", shifts[0]->stage);
    for (unsigned s = 0; s < fd->stage_count; ++s) {
        const dct_friction_stage_def *st = &fd->stages[s];
        if (strcmp(st->name, shifts[0]->stage) == 0) {
            out->given_agrees = st->life_start_km <= out->life_high_km && st->life_end_km >= out->life_low_km;
        }
    }
}

/// The second start's optimum; when the data cannot reject it, the intervals reach it.
static void other_start(const dct_friction_def *fd, const char *const *stages, const diag_state_fit *fit,
                        dct_identify_report *out)
{
    for (size_t i = 0; i < fit->start_count; ++i) {
        if (fit->start_stage[i] == fit->stage_index || !isfinite(fit->start_gap[i])) continue;
        const char *stage = stages[fit->start_stage[i]];
        dct_friction_params p;
        if (state_at(fd, stage, fit->start_u[i], &p) != DCT_OK) continue;
        snprintf(out->alt_stage, sizeof out->alt_stage, "%s", stage);
        lockup(&p, &out->alt_mu_s, &out->alt_gradient_per_mps);
        out->alt_gap = fit->start_gap[i];
        double best =
            fit->start_gap[0] <= fit->start_gap[1] || fit->start_count < 2 ? fit->start_gap[0] : fit->start_gap[1];
        out->alt_evidence = fit->n_effective * 2.0 * log(out->alt_gap / best);
        out->alt_within = out->alt_evidence < CHI2_1_95;
        if (out->alt_within) {
            out->mu_s_low = fmin(out->mu_s_low, out->alt_mu_s);
            out->mu_s_high = fmax(out->mu_s_high, out->alt_mu_s);
            out->gradient_low_per_mps = fmin(out->gradient_low_per_mps, out->alt_gradient_per_mps);
            out->gradient_high_per_mps = fmax(out->gradient_high_per_mps, out->alt_gradient_per_mps);
        }
    }
}

static void fill_nuisance(const diag_state_fit *fit, dct_identify_report *out)
{
    const int l = DIAG_NU_FRICTION_LEVEL;
    for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) {
        out->nuisance[p] = diag_nuisance_factor(p, fit->u[p]);
        out->at_bound[p] = !fit->free[p];
        double v = fit->cov[l][l] * fit->cov[p][p];
        out->level_correlation[p] = v > 0.0 ? fit->cov[l][p] / sqrt(v) : 0.0;
    }
}

dct_status dct_identify(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                        const dct_diag_def *def, dct_identify_report *out, char *err, size_t err_size)
{
    memset(out, 0, sizeof *out);
    int on = model->on_coming_clutch;
    if (shift_count == 0 || !def->problem || on < 0) {
        snprintf(err, err_size, "%s",
                 shift_count == 0 ? "no measured shift"
                 : !def->problem  ? "identify needs the problem (the friction factors compile models)"
                                  : "the problem has no shift (no on-coming clutch)");
        return DCT_ERR_VALUE;
    }
    for (size_t i = 0; i < shift_count; ++i) {
        dct_status st = dct_diag_check_shift(model, shifts[i], err, err_size);
        if (st != DCT_OK) return st;
    }
    const dct_friction_def *fd = &model->frictions[model->clutches[on].friction];
    if (fd->stage_count > DCT_IDENTIFY_MAX_STAGES) {
        snprintf(err, err_size, "friction '%s' has %u life stages: identify compares at most %d", fd->name,
                 fd->stage_count, DCT_IDENTIFY_MAX_STAGES);
        return DCT_ERR_VALUE;
    }
    const char *stages[DCT_IDENTIFY_MAX_STAGES];
    for (unsigned s = 0; s < fd->stage_count; ++s) stages[s] = fd->stages[s].name;
    diag_state_fit *fit = calloc(1, sizeof *fit);
    if (!fit) {
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    dct_status st =
        diag_fit_state(model, def->problem, shifts, shift_count, def, stages, fd->stage_count, fit, err, err_size);
    if (st == DCT_OK) {
        out->shift_count = shift_count;
        snprintf(out->clutch, sizeof out->clutch, "%s", model->clutches[on].name);
        snprintf(out->friction, sizeof out->friction, "%s", fd->name);
        out->look_count = fd->stage_count;
        for (unsigned s = 0; s < fd->stage_count; ++s) {
            snprintf(out->looks[s].stage, sizeof out->looks[s].stage, "%s", stages[s]);
            out->looks[s].gap = fit->stage_gap[s];
        }
        const char *ref = stages[fit->stage_index];
        snprintf(out->reference_stage, sizeof out->reference_stage, "%s", ref);
        double value[2], sd[2], scatter[2];
        state_moments(fd, ref, fit, value, sd, scatter);
        out->sd_curvature[0] = sd[0];
        out->sd_curvature[1] = sd[1];
        out->sd_scatter[0] = scatter[0];
        out->sd_scatter[1] = scatter[1];
        out->have_scatter = fit->fold_count >= 2;
        for (int k = 0; k < 2; ++k) sd[k] = fmax(sd[k], scatter[k]); // the wider of the two
        out->mu_s = value[0];
        out->mu_s_low = value[0] - Z95 * sd[0];
        out->mu_s_high = value[0] + Z95 * sd[0];
        if (fit->profile_ok) { // the level's profile: mu_s is the level times the reference's
            double f_lo = diag_nuisance_factor(DIAG_NU_FRICTION_LEVEL, fit->level_low),
                   f_hi = diag_nuisance_factor(DIAG_NU_FRICTION_LEVEL, fit->level_high),
                   f = diag_nuisance_factor(DIAG_NU_FRICTION_LEVEL, fit->u[DIAG_NU_FRICTION_LEVEL]);
            out->mu_s_profile_low = value[0] * f_lo / f;
            out->mu_s_profile_high = value[0] * f_hi / f;
            out->mu_s_low = fmin(out->mu_s_low, out->mu_s_profile_low);
            out->mu_s_high = fmax(out->mu_s_high, out->mu_s_profile_high);
        }
        out->gradient_per_mps = value[1];
        out->gradient_low_per_mps = value[1] - Z95 * sd[1];
        out->gradient_high_per_mps = value[1] + Z95 * sd[1];
        dct_friction_params p;
        state_at(fd, ref, fit->u, &p);
        out->mu_at_1mps = dct_friction_mu(&p, 1.0, NULL);
        other_start(fd, stages, fit, out);
        place_on_life(fd, out->mu_s, out->mu_s_low, out->mu_s_high, out);
        double span_lo[2], span_hi[2];
        documented_span(fd, ref, span_lo, span_hi);
        out->mu_s_span_low = span_lo[0];
        out->mu_s_span_high = span_hi[0];
        out->gradient_span_low = span_lo[1];
        out->gradient_span_high = span_hi[1];
        out->mu_s_constrained = out->mu_s_high - out->mu_s_low < span_hi[0] - span_lo[0];
        out->gradient_constrained = out->gradient_high_per_mps - out->gradient_low_per_mps < span_hi[1] - span_lo[1];
        out->gradient_agrees = out->law_gradient_per_mps >= out->gradient_low_per_mps &&
                               out->law_gradient_per_mps <= out->gradient_high_per_mps;
        given_stage(fd, shifts, shift_count, out);
        fill_nuisance(fit, out);
        out->intervals = fit->cov_ok;
        out->gap_look = fit->stage_gap[fit->stage_index];
        out->gap = fit->gap;
        out->n_effective = fit->n_effective;
    }
    out->simulations = fit->simulations;
    free(fit);
    return st;
}
