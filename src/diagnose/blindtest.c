// SPDX-License-Identifier: MIT
/// Blind check of the diagnosis (docs/diagnose.md, "Blind check"): draw an effect class and
/// its parameters per case, synthesise training and held-out shifts with a perturbed plant,
/// diagnose them without the truth, and score the answers.
#include "dctcal/blindtest.h"
#include "diagnose/rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/diagnose.h"
#include "dctcal/effects.h"
#include "dctcal/fsutil.h"
#include "dctcal/measured.h"
#include "dctcal/synth.h"

uint64_t dct_blind_variant_seed(uint64_t seed, unsigned k)
{
    uint64_t s = seed * 0xA0761D6478BD642FULL + k;
    return diag_rng_next(&s) & 0x7fffffffffffffffULL; // a seed synth --variant-seed takes too
}

dct_blind_def dct_blind_def_default(void)
{
    dct_blind_def d;
    memset(&d, 0, sizeof d);
    d.cases = 30;
    d.seed = 1;
    d.shifts_per_case = 3;
    d.perturb_fraction = 0.05;
    d.noise_rpm = 2.0;
    d.control = DCT_SHIFT_CONTROL_COUNT;
    d.diag = dct_diag_def_default();
    d.plant = DCT_PLANT_OWN;
    return d;
}

/// Draws a parameter in the strong half of its documented range (the end its table row names,
/// include/dctcal/effects.h), where an effect is large enough to matter for a calibration.
static double draw_param(const dct_effect_param *pp, uint64_t *rng)
{
    double mid = pp->min + 0.5 * (pp->max - pp->min);
    switch (pp->strong) {
    case DCT_STRONG_LOW:
        return diag_rng_uniform(rng, pp->min, mid);
    case DCT_STRONG_MAGNITUDE: { // either sign, large magnitude
        double mag = diag_rng_uniform(rng, 0.5, 1.0);
        return (diag_rng_next(rng) & 1) ? mag * pp->max : mag * pp->min;
    }
    case DCT_STRONG_HIGH:
    default:
        return diag_rng_uniform(rng, mid, pp->max);
    }
}

/// Sets effect e with every parameter drawn in its strong half; spec receives "name:k=v,...".
static void draw_effect(const dct_effect_info *e, uint64_t *rng, dct_effects *fx, char *spec, size_t spec_size)
{
    char err[128];
    char name[64];
    snprintf(name, sizeof name, "%s", e->name);
    dct_effects_apply_spec(name, fx, NULL, err, sizeof err);
    size_t used = (size_t)snprintf(spec, spec_size, "%s:", e->name);
    for (unsigned p = 0; p < e->param_count; ++p) {
        const dct_effect_param *pp = &e->params[p];
        dct_effect_set(e, p, draw_param(pp, rng), fx);
        if (used < spec_size) {
            used += (size_t)snprintf(spec + used, spec_size - used, "%s%s=%.4g", p ? "," : "", pp->key,
                                     dct_effect_get(e, p, fx));
        }
    }
}

/// Whether two effect names are of one family (dct_effect_family: the families, e.g. the
/// kiss point's "kiss_offset" and "oncoming_kiss_offset").
static bool same_family(const char *a, const char *b)
{
    return strcmp(dct_effect_family(a), dct_effect_family(b)) == 0;
}

static bool verdict_matches(const dct_blind_case *c, const char *truth)
{
    if (same_family(c->verdict, truth)) return true;
    // A verdict that names its indistinguishable class counts when the truth's family is in it.
    char list[sizeof c->same_class];
    snprintf(list, sizeof list, "%s", c->same_class);
    char *save = NULL;
    for (char *name = strtok_r(list, ", ", &save); name; name = strtok_r(NULL, ", ", &save))
        if (same_family(name, truth)) return true;
    return false;
}

bool dct_blind_verdict_correct(const dct_blind_case *c)
{
    const char *plus = strchr(c->truth, '+');
    if (plus) {
        char a[sizeof c->truth];
        snprintf(a, sizeof a, "%.*s", (int)(plus - c->truth), c->truth);
        return verdict_matches(c, a) || verdict_matches(c, plus + 1);
    }
    if (strcmp(c->truth_class, "outside library") == 0) return strcmp(c->verdict, "unknown") == 0;
    return verdict_matches(c, c->truth);
}

/// Whether a candidate is (of the family of) the truth or of one of a two-effect truth's parts.
static bool in_truth(const char *truth, const char *name)
{
    char a[96];
    const char *plus = strchr(truth, '+');
    snprintf(a, sizeof a, "%.*s", plus ? (int)(plus - truth) : (int)strlen(truth), truth);
    return same_family(a, name) || (plus && same_family(plus + 1, name));
}

/// Case c's answer from the diagnosis report: the verdict and its numbers, whether it is
/// correct (dct_blind_verdict_correct), in the top two (by family), and whether the injected
/// effect was separable.
static void judge_case(dct_blind_case *c, const dct_diag_report *rep, const dct_blind_def *def)
{
    snprintf(c->verdict, sizeof c->verdict, "%s", rep->effect);
    snprintf(c->same_class, sizeof c->same_class, "%s", rep->same_class);
    c->confidence = rep->confidence;
    c->gap_before = rep->gap_before;
    c->gap_after = rep->gap_after;
    c->shrink = rep->shrink_fraction;
    c->twist_before = rep->twist_gap_before;
    c->twist_after = rep->twist_gap_after;
    c->done = true;
    // Top-2: the two best-scoring effects (not "none").
    size_t seen = 0;
    for (size_t r = 0; r < rep->candidate_count && seen < 2; ++r) {
        if (strcmp(rep->candidates[r].name, "none") == 0) continue;
        if (in_truth(c->truth, rep->candidates[r].name)) c->top2 = true;
        ++seen;
    }
    c->correct = dct_blind_verdict_correct(c);
    if (strcmp(c->truth, "none") == 0) c->top2 = c->correct;
    // Every effect case counts: the diagnosis must name what a car shows, however small.
    (void)def;
    c->separable = strcmp(c->truth_class, "none") != 0;
}

/// Synthesises case k's ns shifts into cases_dir and reads them into shifts[] (the caller frees
/// them); with a variant, every shift is made by that foreign car. False, with c->note, when a
/// shift cannot be made or read. *rng advances by 3 draws per shift made.
static bool synth_case_shifts(const char *problem_path, const dct_blind_def *def, const dct_plant_variant *variant,
                              const dct_effects *fx, const char *spec, const char *cases_dir, unsigned k, uint64_t *rng,
                              dct_measured **shifts, unsigned ns, dct_blind_case *c)
{
    char msg[256];
    for (unsigned j = 0; j < ns; ++j) {
        dct_synth_def sd = dct_synth_def_default();
        sd.rise_rate_bar_per_s = 12.0 + 20.0 * j / (ns > 1 ? ns - 1 : 1) + diag_rng_uniform(rng, -1.0, 1.0);
        sd.max_pressure_bar = diag_rng_uniform(rng, 4.5, 6.5);
        sd.effects = *fx;
        sd.noise_rpm = def->noise_rpm;
        sd.perturb_fraction = variant ? 0.0 : def->perturb_fraction;
        sd.variant = variant;
        sd.seed = diag_rng_next(rng) & 0xffffffffULL;
        sd.fidelity = DCT_FIDELITY_FAST;
        sd.control = def->control;
        sd.effect_names = spec;
        char prefix[4200], path[4300];
        snprintf(prefix, sizeof prefix, "%s/case%02u_shift%u", cases_dir, k, j);
        if (dct_synth_write(problem_path, &sd, prefix, msg, sizeof msg) != DCT_OK) {
            snprintf(c->note, sizeof c->note, "synth failed: %.200s", msg);
            return false;
        }
        snprintf(path, sizeof path, "%s.csv", prefix);
        if (dct_measured_load(path, &shifts[j], msg, sizeof msg) != DCT_OK) {
            snprintf(c->note, sizeof c->note, "reading the synthetic shift failed: %.200s", msg);
            return false;
        }
    }
    return true;
}

dct_status dct_blindtest_run(const char *problem_path, const dct_blind_def *def, const char *out_dir,
                             dct_blind_summary *sum, char *err, size_t err_size)
{
    memset(sum, 0, sizeof *sum);
    sum->plant = def->plant == DCT_PLANT_FOREIGN ? DCT_PLANT_FOREIGN : DCT_PLANT_OWN;
    dct_problem *problem = NULL;
    dct_problem_error perr;
    if (dct_problem_load(problem_path, &problem, &perr) != DCT_OK) {
        snprintf(err, err_size, "%s", perr.message);
        return DCT_ERR_PARSE;
    }
    // The diagnosis replays the recorded commands (no controller): only the synthesis uses it.
    sum->control = def->control != DCT_SHIFT_CONTROL_COUNT ? def->control
                   : problem->shift                        ? problem->shift->control
                                                           : DCT_SHIFT_CONTROL_COORDINATED;
    char msg[256];
    dct_model *model = dct_model_create(problem, msg, sizeof msg);
    dct_diag_def diag = def->diag;
    diag.problem = problem; // the nuisance models are compiled from it
    if (!model) {
        snprintf(err, err_size, "%s", msg);
        dct_problem_free(problem);
        return DCT_ERR_VALUE;
    }
    char cases_dir[4096];
    dct_path_join(cases_dir, sizeof cases_dir, out_dir, "cases");
    if (dct_mkdirs(cases_dir) != DCT_OK) {
        snprintf(err, err_size, "cannot create %s", cases_dir);
        dct_model_destroy(model);
        dct_problem_free(problem);
        return DCT_ERR_IO;
    }
    // The classes drawn in turn: every candidate, none, two effects, and one outside the library.
    const dct_effect_info *library[32];
    size_t nlib = 0;
    const dct_effect_info *outside = NULL;
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        // An effect acting only through the engine torque is in the recording, which the
        // diagnosis replays: a blind case of it would be a "none" case in disguise.
        if (e->candidate && !e->acts_through_engine_torque && nlib < 32)
            library[nlib++] = e;
        else if (!e->candidate)
            outside = e;
    }
    size_t n_classes = nlib + 3; // + none, two-effect, out-of-library
    uint64_t rng = def->seed * 0x9E3779B97F4A7C15ULL + 7;
    dct_status st = DCT_OK;
    for (unsigned k = 0; k < def->cases && k < DCT_BLIND_MAX_CASES && st == DCT_OK; ++k) {
        dct_blind_case *c = &sum->cases[k];
        size_t cls = (k + (size_t)def->seed) % n_classes;
        dct_effects fx;
        memset(&fx, 0, sizeof fx);
        char spec[256] = "none";
        if (cls < nlib) {
            snprintf(c->truth, sizeof c->truth, "%s", library[cls]->name);
            snprintf(c->truth_class, sizeof c->truth_class, "%s", library[cls]->name);
            draw_effect(library[cls], &rng, &fx, spec, sizeof spec);
        } else if (cls == nlib) {
            snprintf(c->truth, sizeof c->truth, "none");
            snprintf(c->truth_class, sizeof c->truth_class, "none");
        } else if (cls == nlib + 1) {
            size_t a = diag_rng_next(&rng) % nlib, b = (a + 1 + diag_rng_next(&rng) % (nlib - 1)) % nlib;
            char s1[120], s2[120];
            draw_effect(library[a], &rng, &fx, s1, sizeof s1);
            draw_effect(library[b], &rng, &fx, s2, sizeof s2);
            snprintf(c->truth, sizeof c->truth, "%s+%s", library[a]->name, library[b]->name);
            snprintf(c->truth_class, sizeof c->truth_class, "two effects");
            snprintf(spec, sizeof spec, "%.120s + %.120s", s1, s2);
        } else {
            snprintf(c->truth, sizeof c->truth, "%s", outside ? outside->name : "none");
            snprintf(c->truth_class, sizeof c->truth_class, "outside library");
            if (outside) draw_effect(outside, &rng, &fx, spec, sizeof spec);
        }
        snprintf(c->spec, sizeof c->spec, "%s", spec);
        // Foreign plant: one variant (one car) for every shift of the case.
        dct_plant_variant variant;
        bool ok = true;
        if (sum->plant == DCT_PLANT_FOREIGN) {
            c->variant_seed = dct_blind_variant_seed(def->seed, k);
            if (dct_plant_variant_draw(problem, c->variant_seed, &variant) != DCT_OK) {
                snprintf(c->note, sizeof c->note, "the problem has more elements than a plant variant holds");
                ok = false;
            }
        }
        // Training and held-out shifts at several operating points (rise rate, max pressure).
        dct_measured *shifts[8] = {0};
        unsigned ns = def->shifts_per_case < 8 ? def->shifts_per_case : 8;
        const dct_plant_variant *v = sum->plant == DCT_PLANT_FOREIGN ? &variant : NULL;
        ok = ok && synth_case_shifts(problem_path, def, v, &fx, spec, cases_dir, k, &rng, shifts, ns, c);
        if (ok) {
            dct_diag_report *rep = calloc(1, sizeof *rep);
            if (rep && dct_diagnose(model, shifts, ns, &diag, rep, msg, sizeof msg) == DCT_OK) {
                judge_case(c, rep, def);
            } else {
                snprintf(c->note, sizeof c->note, "diagnosis failed: %.200s", msg);
            }
            free(rep);
        }
        for (unsigned j = 0; j < ns; ++j) dct_measured_free(shifts[j]);
        ++sum->case_count;
        if (def->progress) def->progress(def->progress_user, k + 1, def->cases, c);
    }
    dct_model_destroy(model);
    dct_problem_free(problem);
    return st;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

void dct_blind_score(const dct_blind_summary *s, dct_blind_scores *out)
{
    memset(out, 0, sizeof *out);
    double shrinks[DCT_BLIND_MAX_CASES] = {0};
    size_t ns = 0;
    for (size_t k = 0; k < s->case_count; ++k) {
        const dct_blind_case *c = &s->cases[k];
        if (!c->done) {
            ++out->failed;
            continue;
        }
        bool in_lib = strcmp(c->truth_class, "none") != 0 && strcmp(c->truth_class, "outside library") != 0 &&
                      strcmp(c->truth_class, "two effects") != 0;
        if (in_lib && c->separable) {
            ++out->separable;
            out->top1_separable += c->correct;
            out->top2_separable += c->top2;
        }
        if (in_lib) {
            ++out->library;
            out->top1_library += c->correct;
        }
        if (strcmp(c->truth_class, "none") == 0) {
            ++out->none_cases;
            out->false_alarms += strcmp(c->verdict, "none") != 0;
        }
        if (strcmp(c->truth_class, "outside library") == 0) {
            ++out->outside_cases;
            out->outside_unknown += strcmp(c->verdict, "unknown") == 0;
            if (c->separable) {
                ++out->outside_detectable;
                out->outside_detectable_unknown += strcmp(c->verdict, "unknown") == 0;
            }
        }
        if (strcmp(c->truth_class, "two effects") == 0) {
            ++out->two_cases;
            out->two_correct += c->correct;
        }
        if ((in_lib || strcmp(c->truth_class, "two effects") == 0) && c->separable && ns < DCT_BLIND_MAX_CASES) {
            shrinks[ns++] = c->shrink;
        }
        int bin = c->confidence < 0.5 ? 0 : c->confidence < 0.8 ? 1 : 2;
        ++out->conf_count[bin];
        out->conf_correct[bin] += c->correct;
        out->conf_mean[bin] += c->confidence;
    }
    for (int b = 0; b < 3; ++b) {
        if (out->conf_count[b]) out->conf_mean[b] /= out->conf_count[b];
    }
    qsort(shrinks, ns, sizeof shrinks[0], cmp_double);
    out->median_shrink = ns ? (ns % 2 ? shrinks[ns / 2] : 0.5 * (shrinks[ns / 2 - 1] + shrinks[ns / 2])) : NAN;
}
