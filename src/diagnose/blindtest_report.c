// SPDX-License-Identifier: MIT
/// The blind check's report (docs/diagnose.md, "Blind check"): blindtest.csv, one row per
/// case, and blindtest.md, the scores against their targets, the confidence calibration, the
/// confusion matrix and the cases.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "base/num_text.h"
#include "dctcal/blindtest.h"
#include "dctcal/fsutil.h"

/// a / b as the report shows it: "—" over no cases.
static dct_num_text ratio(unsigned a, unsigned b)
{
    return dct_num(b ? (double)a / (double)b : NAN, 2);
}

/// One row per case; a foreign plant's rows end with plant,variant_seed (the own plant's
/// columns are those they always were).
static void write_csv_rows(FILE *fp, const dct_blind_summary *sum)
{
    const bool foreign = sum->plant == DCT_PLANT_FOREIGN;
    fprintf(fp,
            "case,truth,truth_class,injected,verdict,same_class,correct,top2,separable,confidence,gap_before,gap_"
            "after,shrink,twist_before,twist_after,note%s\n",
            foreign ? ",plant,variant_seed" : "");
    for (size_t k = 0; k < sum->case_count; ++k) {
        const dct_blind_case *c = &sum->cases[k];
        char spec[256], sc2[256];
        snprintf(spec, sizeof spec, "%s", c->spec);
        snprintf(sc2, sizeof sc2, "%s", c->same_class);
        for (char *p = spec; *p; ++p)
            if (*p == ',') *p = ';';
        for (char *p = sc2; *p; ++p)
            if (*p == ',') *p = ';';
        // A number that does not exist (a failed replay's infinite gap) is an empty field.
        fprintf(fp, "%zu,%s,%s,%s,%s,%s,%d,%d,%d,%s,%s,%s,%s,%s,%s,%s", k, c->truth, c->truth_class, spec, c->verdict,
                sc2, c->correct, c->top2, c->separable, dct_num_or(c->confidence, 4, "").s,
                dct_num_or(c->gap_before, 4, "").s, dct_num_or(c->gap_after, 4, "").s, dct_num_or(c->shrink, 4, "").s,
                dct_num_or(c->twist_before, 4, "").s, dct_num_or(c->twist_after, 4, "").s, c->note);
        if (foreign) fprintf(fp, ",foreign,%llu", (unsigned long long)c->variant_seed);
        fprintf(fp, "\n");
    }
}

/// How the check was made (the shift control the shifts were synthesised under: `control`; the
/// plant that made them: `plant`), and the scores against their targets.
static void write_md_scores(FILE *fp, const dct_blind_def *def, const dct_blind_scores *sc, const char *problem_path,
                            const char *out_dir, dct_shift_control control, dct_plant_mode plant)
{
    const char *mode = control == DCT_SHIFT_CONTROL_PAPER ? "paper" : "coordinated";
    const bool given = def->control != DCT_SHIFT_CONTROL_COUNT;
    const bool foreign = plant == DCT_PLANT_FOREIGN;
    // Every option that changes the run, so that the line makes the same run again (the
    // defaults of the command line are not the library's: --refit is 3 there).
    char refit[160];
    int used = snprintf(refit, sizeof refit, "--refit %u --shifts %u --fit-evaluations %u --noise-rpm %g ",
                        def->diag.refit_effects, def->shifts_per_case, def->diag.fit_evaluations, def->noise_rpm);
    if (!foreign && used > 0 && (size_t)used < sizeof refit)
        snprintf(refit + used, sizeof refit - (size_t)used, "--perturb %g ", def->perturb_fraction);
    fprintf(fp,
            "# Blind check of the gap diagnosis\n\nMade by `dctcal blindtest %s --cases %u --seed %llu --threads %u "
            "%s%s%s%s%s--out %s` "
            "(%u shifts per case at rise rates 12-32 bar/s, one held out per cross-validation fold; ",
            problem_path, def->cases, (unsigned long long)def->seed, def->diag.threads, given ? "--shift-control " : "",
            given ? mode : "", given ? " " : "", foreign ? "--plant foreign " : "", refit, out_dir,
            def->shifts_per_case);
    if (foreign) {
        fprintf(fp, "plant: **foreign** - each case's shifts made by its own structurally different variant of the "
                    "vehicle, drawn from the case's variant seed (docs/blindtest.md: parameters up to ±20 %%, another "
                    "damping model, lumping and shaft compliance, piston path and recorder); ");
    } else {
        fprintf(fp, "plant: **own** - dctcal's plant perturbed by ±%.0f %% in every inertia and shaft stiffness; ",
                100.0 * def->perturb_fraction);
    }
    fprintf(fp,
            "%.1f rpm speed noise; synthetic data from the fast-fidelity "
            "plant under the %s shift control (%s), diagnosis with the fast model replaying the recorded "
            "commands; nuisance fit budget %u simulations per shift).\n\n",
            def->noise_rpm, mode, given ? "--shift-control" : "the problem's shift.control", def->diag.fit_evaluations);
    fprintf(fp, "| score | value | target |\n|---|---|---|\n");
    fprintf(fp, "| top-1, single effects (%u cases) | %s | >= 0.85 |\n", sc->separable,
            ratio(sc->top1_separable, sc->separable).s);
    fprintf(fp, "| top-2, separable single effects | %s | |\n", ratio(sc->top2_separable, sc->separable).s);
    fprintf(fp, "| top-1, every single library effect (%u cases) | %s | |\n", sc->library,
            ratio(sc->top1_library, sc->library).s);
    fprintf(fp, "| false alarms on none (%u cases) | %s | <= 0.10 |\n", sc->none_cases,
            ratio(sc->false_alarms, sc->none_cases).s);
    fprintf(fp, "| outside-library effect called unknown (%u cases) | %s | >= 0.70 |\n", sc->outside_cases,
            ratio(sc->outside_unknown, sc->outside_cases).s);
    fprintf(
        fp,
        "| outside-library effect called unknown, where the none test did not explain its gap (%u cases) | %s | |\n",
        sc->outside_detectable, ratio(sc->outside_detectable_unknown, sc->outside_detectable).s);
    fprintf(fp, "| two-effect cases, one of the two named (%u cases) | %s | |\n", sc->two_cases,
            ratio(sc->two_correct, sc->two_cases).s);
    fprintf(fp, "| median held-out shrink, separable effect cases | %s | >= 0.7 |\n", dct_num(sc->median_shrink, 2).s);
    fprintf(fp, "| cases that could not be run | %u | |\n\n", sc->failed);
    fprintf(fp, "\"Separable\" counts every case with an injected effect. A verdict is right when it names the "
                "truth's family (docs/effects.md: hydraulic_lag and pressure_overshoot are one, the two kiss "
                "offsets another) or the truth's family is in its indistinguishable class.\n\n");
    fprintf(fp, "## Confidence calibration\n\n| confidence bin | cases | mean confidence | fraction correct "
                "|\n|---|---|---|---|\n");
    static const char *bins[3] = {"[0, 0.5)", "[0.5, 0.8)", "[0.8, 1]"};
    for (int b = 0; b < 3; ++b) {
        fprintf(fp, "| %s | %u | %s | %s |\n", bins[b], sc->conf_count[b], dct_num(sc->conf_mean[b], 2).s,
                ratio(sc->conf_correct[b], sc->conf_count[b]).s);
    }
}

/// Confusion matrix: truth class (rows) x verdict (columns).
static void write_md_confusion(FILE *fp, const dct_blind_summary *sum)
{
    const char *labels[24];
    size_t nl = 0;
    labels[nl++] = "none";
    for (size_t i = 0; i < dct_effect_count() && nl < 22; ++i) {
        if (dct_effect_at(i)->candidate) labels[nl++] = dct_effect_at(i)->name;
    }
    labels[nl++] = "unknown";
    fprintf(fp, "\n## Confusion matrix (rows: injected class, columns: verdict)\n\n| injected |");
    for (size_t j = 0; j < nl; ++j) fprintf(fp, " %s |", labels[j]);
    fprintf(fp, "\n|---|");
    for (size_t j = 0; j < nl; ++j) fprintf(fp, "---|");
    fprintf(fp, "\n");
    const char *rows[26];
    size_t nr = 0;
    for (size_t j = 0; j + 1 < nl; ++j) rows[nr++] = labels[j];
    rows[nr++] = "two effects";
    rows[nr++] = "outside library";
    for (size_t i = 0; i < nr; ++i) {
        fprintf(fp, "| %s |", rows[i]);
        for (size_t j = 0; j < nl; ++j) {
            unsigned n = 0;
            for (size_t k = 0; k < sum->case_count; ++k) {
                const dct_blind_case *c = &sum->cases[k];
                n += c->done && strcmp(c->truth_class, rows[i]) == 0 && strcmp(c->verdict, labels[j]) == 0;
            }
            if (n)
                fprintf(fp, " %u |", n);
            else
                fprintf(fp, "  |");
        }
        fprintf(fp, "\n");
    }
}

/// The cases; a foreign plant's add the variant seed that made each (synth --plant foreign
/// --variant-seed K makes that car again).
static void write_md_cases(FILE *fp, const dct_blind_summary *sum)
{
    const bool foreign = sum->plant == DCT_PLANT_FOREIGN;
    fprintf(fp,
            "\n## Cases\n\n| # | injected | verdict | same class | correct | confidence | gap before | gap after | "
            "shrink | twist gap before | twist gap after |%s\n|---|---|---|---|---|---|---|---|---|---|---|%s\n",
            foreign ? " variant seed |" : "", foreign ? "---|" : "");
    for (size_t k = 0; k < sum->case_count; ++k) {
        const dct_blind_case *c = &sum->cases[k];
        fprintf(fp, "| %zu | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |", k, c->spec,
                c->done ? c->verdict : c->note, c->same_class, c->correct ? "yes" : "no", dct_num(c->confidence, 2).s,
                dct_num(c->gap_before, 1).s, dct_num(c->gap_after, 1).s, dct_num(c->shrink, 2).s,
                dct_num(c->twist_before, 1).s, dct_num(c->twist_after, 1).s);
        if (foreign) fprintf(fp, " %llu |", (unsigned long long)c->variant_seed);
        fprintf(fp, "\n");
    }
}

dct_status dct_blind_write_report(const dct_blind_summary *summary, const dct_blind_scores *scores,
                                  const dct_blind_def *def, const char *problem_path, const char *out_dir,
                                  const char *dir)
{
    char path[4096];
    dct_atomic_file f;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "blindtest.csv")) != DCT_OK) return DCT_ERR_IO;
    write_csv_rows(f.fp, summary);
    if (dct_atomic_commit(&f) != DCT_OK) return DCT_ERR_IO;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "blindtest.md")) != DCT_OK) return DCT_ERR_IO;
    write_md_scores(f.fp, def, scores, problem_path, out_dir, summary->control, summary->plant);
    write_md_confusion(f.fp, summary);
    write_md_cases(f.fp, summary);
    return dct_atomic_commit(&f) != DCT_OK ? DCT_ERR_IO : DCT_OK;
}
