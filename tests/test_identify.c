// SPDX-License-Identifier: MIT
/// The friction state from synthetic shifts whose life the estimate is not told (dctcal's own
/// plant, +-5 % in its inertias and stiffnesses): a worn car between two stage midpoints with
/// a hydraulic lag is placed at its life within the interval, its static coefficient within
/// its interval; a final-stage car whose sidecars wrongly say "early" is named final, the
/// disagreement reported, and the friction its recordings imply (the engine side's torque
/// balance) matches the fitted replay; a stage the problem lacks is refused. The independent-plant
/// scores are in results/identify_dev1/ (tools/dev1_identify.py): they take minutes.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "check.h"
#include "dctcal/friction.h"
#include "dctcal/identify.h"
#include "dctcal/measured.h"
#include "dctcal/synth.h"
#include "folder_check.h"
#include "sim_fixture.h"

static char dir[256];
static const char *const problem_path = "problems/sedan_dct6.yaml";

/// Three shifts of the default car at life_km with the effect (NULL: none), at rise rates 12, 22,
/// 32 bar/s and maximum pressures 5, 5.5, 6 bar, the plant's inertias and stiffnesses scaled by
/// up to +-perturb; each sidecar's stage replaced by `stage` (NULL: removed).
static void make_shifts(const char *name, double life_km, const char *effect_spec, const char *stage, double perturb,
                        dct_measured **shifts)
{
    for (unsigned j = 0; j < 3; ++j) {
        dct_synth_def sd = dct_synth_def_default();
        char err[256];
        if (effect_spec) CHECK(dct_effects_apply_spec(effect_spec, &sd.effects, NULL, err, sizeof err) == DCT_OK);
        sd.life_km = life_km;
        sd.rise_rate_bar_per_s = 12.0 + 10.0 * j;
        sd.max_pressure_bar = 5.0 + 0.5 * j;
        sd.perturb_fraction = perturb;
        sd.seed = 300 + j;
        sd.fidelity = DCT_FIDELITY_FAST;
        sd.effect_names = effect_spec;
        char prefix[400], path[420];
        snprintf(prefix, sizeof prefix, "%s/%s%u", dir, name, j);
        CHECK(dct_synth_write(problem_path, &sd, prefix, err, sizeof err) == DCT_OK);
        snprintf(path, sizeof path, "%s.csv", prefix);
        CHECK(dct_measured_load(path, &shifts[j], err, sizeof err) == DCT_OK);
        free(shifts[j]->stage);
        shifts[j]->stage = stage ? strdup(stage) : NULL;
    }
}

static void free_shifts(dct_measured **s)
{
    for (unsigned i = 0; i < 3; ++i) dct_measured_free(s[i]);
}

/// The median of |mu implied by the recordings / mu of the fitted replay - 1| in friction.dat.
static double friction_mismatch(void)
{
    char path[400];
    snprintf(path, sizeof path, "%s/friction.dat", dir);
    FILE *fp = fopen(path, "r");
    if (!fp) return INFINITY;
    static double rel[200000];
    size_t n = 0;
    double slip, mu_meas, slip_fit, mu_fit; // "NaN NaN" where the replay's clutch sticks: skipped
    char line[256];
    while (fgets(line, sizeof line, fp) && n < 200000) {
        if (sscanf(line, "%lf %lf %lf %lf", &slip, &mu_meas, &slip_fit, &mu_fit) == 4 && mu_fit > 0.0)
            rel[n++] = fabs(mu_meas / mu_fit - 1.0);
    }
    fclose(fp);
    for (size_t i = 1; i < n; ++i)
        for (size_t j = i; j > 0 && rel[j] < rel[j - 1]; --j) {
            double t = rel[j];
            rel[j] = rel[j - 1];
            rel[j - 1] = t;
        }
    return n ? rel[n / 2] : INFINITY;
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/dctcal_identify_XXXXXX");
    if (!mkdtemp(dir)) return 2;
    fixture f = {0};
    dct_problem_error perr;
    if (dct_problem_load(problem_path, &f.problem, &perr) != DCT_OK) return 2;
    f.model = dct_model_create(f.problem, NULL, 0);
    dct_diag_def def = dct_diag_def_default();
    def.problem = f.problem;
    dct_identify_report *rep = calloc(1, sizeof *rep);
    char err[512];
    const dct_friction_def *fd = &f.model->frictions[f.model->clutches[f.model->on_coming_clutch].friction];

    // 1. A car at 175 000 km (a quarter of the way from the metaphase's midpoint to the final
    // stage's) with a hydraulic lag, no stage in its sidecars.
    const double life_km = 175000.0;
    dct_friction_params truth;
    CHECK(dct_friction_for_life(fd, life_km, &truth) == DCT_OK);
    dct_measured *worn[3] = {0};
    make_shifts("worn", life_km, "hydraulic_lag:tau_s=0.03,dead_time_s=0.012", NULL, 0.05, worn);
    CHECK(dct_identify(f.model, worn, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("worn: stage %s, life %.0f km (%.0f .. %.0f), mu_s %.4f (%.4f .. %.4f, true %.4f), given %d\n", rep->stage,
           rep->life_km, rep->life_low_km, rep->life_high_km, rep->mu_s, rep->mu_s_low, rep->mu_s_high, truth.mu_s,
           rep->given_agrees);
    CHECK(strcmp(rep->stage, "metaphase") == 0); // 175 000 km lies in its 100 000 .. 200 000 km
    CHECK(rep->life_low_km <= life_km && life_km <= rep->life_high_km);
    CHECK(rep->mu_s_low <= truth.mu_s && truth.mu_s <= rep->mu_s_high);
    // What the friction factors' ranges allow at the reference stage: friction_level alone
    // spans 1/1.15 .. 1.15 of its mu_s (+-14 %), and the three shifts narrow that.
    CHECK(rep->mu_s_span_low < rep->mu_s && rep->mu_s < rep->mu_s_span_high);
    CHECK(rep->mu_s_span_high - rep->mu_s_span_low > 0.2 * rep->mu_s);
    CHECK(rep->mu_s_constrained == (rep->mu_s_high - rep->mu_s_low < rep->mu_s_span_high - rep->mu_s_span_low));
    CHECK(rep->mu_s_constrained);
    CHECK(rep->gradient_span_low < rep->gradient_span_high);
    CHECK(rep->given_agrees == -1 && rep->given_stage[0] == '\0');
    CHECK(rep->beyond == 0);
    free_shifts(worn);

    // 2. A final-stage car (275 000 km: on the law's last plateau) with its nominal plant, whose
    // sidecars say "early": the estimate does not use them and names final; the disagreement is
    // reported. (Its life interval ends just before the plateau: on its own plant the replay
    // reads mu_s 0.3 % high, about two standard deviations; docs/identify.md section 2.)
    dct_measured *old[3] = {0};
    make_shifts("old", 275000.0, NULL, "early", 0.0, old);
    CHECK(dct_identify(f.model, old, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("old: stage %s, life %.0f km (%.0f .. %.0f), mu_s %.4f (%.4f .. %.4f), given %s agrees %d\n", rep->stage,
           rep->life_km, rep->life_low_km, rep->life_high_km, rep->mu_s, rep->mu_s_low, rep->mu_s_high,
           rep->given_stage, rep->given_agrees);
    CHECK(strcmp(rep->stage, "final") == 0);
    // Unperturbed plant: mu_s to about 0.0002 (docs/identify.md), a hundredth of the span.
    CHECK(rep->mu_s_constrained && rep->mu_s_high - rep->mu_s_low < 0.1 * (rep->mu_s_span_high - rep->mu_s_span_low));
    CHECK(strcmp(rep->given_stage, "early") == 0 && rep->given_agrees == 0);
    // The friction the recordings imply (the engine side's torque balance over the fitted
    // replay's clamp force) is, on the plant that made the data, the replay's own friction up
    // to the differentiated speed noise: 2 rpm averaged over 11 samples (500 Hz, +-10 ms) and
    // differenced over 12 ms is about 7 rad/s^2, times the engine side's 0.21 kg m^2 about
    // 1.6 N m, about 1 % of the ~130 N m the clutch carries in the inertia phase: the median
    // stays below 3 %.
    CHECK(dct_identify_write(f.model, old, 3, &def, rep, dir, err, sizeof err) == DCT_OK);
    char own[300]; // the same report alone in a folder: only the names identify checks before it runs
    snprintf(own, sizeof own, "%s/report", dir);
    CHECK(mkdir(own, 0700) == 0);
    CHECK(dct_identify_write(f.model, old, 3, &def, rep, own, err, sizeof err) == DCT_OK);
    CHECK(folder_unlisted(own, dct_identify_result_names) == 0);
    double mismatch = friction_mismatch();
    printf("old: median |mu implied / mu fitted - 1| = %.3f\n", mismatch);
    CHECK(mismatch < 0.03);

    // 3. A stage the problem lacks is refused, naming the key.
    free(old[0]->stage);
    old[0]->stage = strdup("brand_new");
    CHECK(dct_identify(f.model, old, 3, &def, rep, err, sizeof err) == DCT_ERR_VALUE);
    CHECK(strstr(err, "'stage'") != NULL && strstr(err, "brand_new") != NULL);
    free_shifts(old);

    free(rep);
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return check_report("test_identify");
}
