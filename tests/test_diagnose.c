// SPDX-License-Identifier: MIT
/// The gap diagnosis on synthetic shifts whose truth it is not told: the output-speed channel
/// is the final-drive pinion's shaft; the paper's own situation (a hydraulic lag the nominal
/// model lacks) is found and its gap and shift-time error shrink; a heavier car with no effect
/// is called "none" and its mass is found by the nuisance fit; a late drum-speed sensor is
/// named with its channel and delay; a two-stage damper (outside the library) is "unknown"; an
/// on-coming kiss-point offset is named in the kiss family; bad measured files fail with a
/// clear message. The independent-plant scores are in
/// results/diagnose_dev1/ (tools/dev1_diagnose.sh), not here: they take minutes.
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "check.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"
#include "dctcal/synth.h"
#include "folder_check.h"
#include "sim_fixture.h"

static char dir[256];
static const char *const problem_path = "problems/sedan_dct6.yaml"; ///< the default car (coordinated control)

/// n shifts of the car at `problem` with the effect (NULL: none) and sensor offset (NULL: none),
/// at rise rates 12, 22, 32 bar/s and maximum pressures 5, 5.5, 6 bar, a +-5 % plant, seeds 100+.
static void make_shifts_of(const char *problem, const char *name, const char *effect_spec, const char *sensor_spec,
                           dct_measured **shifts, unsigned n)
{
    for (unsigned j = 0; j < n; ++j) {
        dct_synth_def sd = dct_synth_def_default();
        char err[256];
        if (effect_spec) {
            CHECK(dct_effects_apply_spec(effect_spec, &sd.effects, NULL, err, sizeof err) == DCT_OK);
        }
        if (sensor_spec) {
            CHECK(dct_effects_apply_spec(sensor_spec, &sd.effects, &sd.sensor_offset, err, sizeof err) == DCT_OK);
        }
        sd.rise_rate_bar_per_s = 12.0 + 10.0 * j;
        sd.max_pressure_bar = 5.0 + 0.5 * j;
        sd.perturb_fraction = 0.05;
        sd.seed = 100 + j;
        sd.fidelity = DCT_FIDELITY_FAST;
        sd.effect_names = effect_spec;
        char prefix[400], path[420];
        snprintf(prefix, sizeof prefix, "%s/%s%u", dir, name, j);
        CHECK(dct_synth_write(problem, &sd, prefix, err, sizeof err) == DCT_OK);
        snprintf(path, sizeof path, "%s.csv", prefix);
        CHECK(dct_measured_load(path, &shifts[j], err, sizeof err) == DCT_OK);
    }
}

static void make_shifts(const char *name, const char *effect_spec, dct_measured **shifts, unsigned n)
{
    make_shifts_of(problem_path, name, effect_spec, NULL, shifts, n);
}

/// problem_path with the vehicle's mass scaled by `factor`, written to path.
static int write_heavier_problem(const char *path, double factor)
{
    FILE *in = fopen(problem_path, "r"), *out = fopen(path, "w");
    if (!in || !out) {
        if (in) fclose(in);
        if (out) fclose(out);
        return -1;
    }
    char line[1024];
    double mass;
    while (fgets(line, sizeof line, in)) {
        if (sscanf(line, "  mass_kg: %lf", &mass) == 1)
            fprintf(out, "  mass_kg: %.6g\n", mass * factor);
        else
            fputs(line, out);
    }
    fclose(in);
    return fclose(out) == 0 ? 0 : -1;
}

static void free_shifts(dct_measured **s, unsigned n)
{
    for (unsigned i = 0; i < n; ++i) dct_measured_free(s[i]);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/dctcal_diag_XXXXXX");
    if (!mkdtemp(dir)) return 2;
    fixture f = {0};
    dct_problem_error perr;
    if (dct_problem_load(problem_path, &f.problem, &perr) != DCT_OK) return 2;
    f.model = dct_model_create(f.problem, NULL, 0);
    dct_diag_def def = dct_diag_def_default();
    dct_diag_report *rep = calloc(1, sizeof *rep);
    char err[512];

    def.problem = f.problem;

    // 0. The output-speed channel is the final-drive pinion's shaft: differential speed x 70/17.
    // Before the command the car accelerates smoothly, so the pinion runs at the wheels' speed
    // times the final drive, within the half shafts' twist rate and the recorder noise.
    dct_measured *probe[1] = {0};
    make_shifts("probe", NULL, probe, 1);
    const double wheel_radius_m = f.problem->vehicle->wheel_radius_m, final_drive = 70.0 / 17.0;
    double wheel_rpm = probe[0]->vehicle_speed_kmh[10] / 3.6 / wheel_radius_m * 60.0 / (2.0 * 3.141592653589793);
    printf("output shaft %.1f rpm, wheels x 70/17 = %.1f rpm\n", probe[0]->output_shaft_speed_rpm[10],
           wheel_rpm * final_drive);
    CHECK(fabs(probe[0]->output_shaft_speed_rpm[10] / (wheel_rpm * final_drive) - 1.0) < 0.03);
    free_shifts(probe, 1);

    // 1. The paper's situation: the test car's actuator lags the ideal one of the model.
    dct_measured *lag[3] = {0};
    make_shifts("lag", "hydraulic_lag:tau_s=0.03,dead_time_s=0.012", lag, 3);
    CHECK(dct_diagnose(f.model, lag, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("lag: verdict %s (same class: %s), gap %.1f -> nuisance %.1f -> %.1f, share %.2f, shift-time error %.1f -> "
           "%.1f ms\n",
           rep->effect, rep->same_class, rep->gap_before, rep->gap_nuisance, rep->gap_after, rep->effect_share,
           1e3 * rep->shift_time_error_before_s, 1e3 * rep->shift_time_error_after_s);
    CHECK(strcmp(rep->effect, "hydraulic_lag") == 0 || strstr(rep->same_class, "hydraulic_lag") != NULL);
    CHECK(rep->holdout && rep->folds == 3 && rep->heldout_count == 1 && rep->train_count == 2);
    CHECK(rep->shrink_fraction >= 0.7);                       // the target for a correctly named case
    CHECK(rep->params[0] >= 0.015 && rep->params[0] <= 0.05); // tau 30 ms, within the 5-level grid's reach
    CHECK(rep->effect_share >= def.min_effect_share);
    CHECK(rep->shift_time_error_after_s < 0.5 * rep->shift_time_error_before_s);
    CHECK(dct_diag_write(f.model, lag, 3, &def, rep, dir, err, sizeof err) == DCT_OK);
    char own[300]; // the same report alone in a folder: only the names diagnose checks before it runs
    snprintf(own, sizeof own, "%s/report", dir);
    CHECK(mkdir(own, 0700) == 0);
    CHECK(dct_diag_write(f.model, lag, 3, &def, rep, own, err, sizeof err) == DCT_OK);
    CHECK(folder_unlisted(own, dct_diag_result_names) == 0);
    free_shifts(lag, 3);

    // 2. A car with no effect but 6 % heavier than nominal (passengers): the nuisance fit finds
    // the mass within its resolution, and no effect is named.
    char heavy_path[400];
    snprintf(heavy_path, sizeof heavy_path, "%s/heavy.yaml", dir);
    CHECK(write_heavier_problem(heavy_path, 1.06) == 0);
    dct_measured *clean[3] = {0};
    make_shifts_of(heavy_path, "heavy", NULL, NULL, clean, 3);
    CHECK(dct_diagnose(f.model, clean, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("heavy, no effect: verdict %s, gap %.1f -> %.1f (noise %.2f, scatter %.2f), mass factor %.3f\n", rep->effect,
           rep->gap_before, rep->gap_nuisance, rep->noise_gap, rep->scatter_gap, rep->nuisance[2]);
    CHECK(strcmp(rep->effect, "none") == 0);
    CHECK(strcmp(dct_diag_nuisance_name(2), "vehicle_mass") == 0);
    CHECK(fabs(rep->nuisance[2] - 1.06) < 0.02);
    CHECK(rep->gap_nuisance < rep->gap_before);
    // One shift only: answered, and flagged as without hold-out.
    CHECK(dct_diagnose(f.model, clean, 1, &def, rep, err, sizeof err) == DCT_OK);
    CHECK(!rep->holdout && rep->folds == 1);
    free_shifts(clean, 3);

    // 3. A drum-speed sensor that reports 20 ms late: sensor_delay on that channel, the delay
    // within one step of the 2 ms grid.
    dct_measured *late[3] = {0};
    make_shifts_of(problem_path, "late", NULL, "sensor_offset:channel=drum_speed_rpm,s=0.02", late, 3);
    CHECK(dct_diagnose(f.model, late, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("late drum sensor: verdict %s %s %.1f ms, share %.2f\n", rep->effect, rep->channel, 1e3 * rep->params[0],
           rep->effect_share);
    CHECK(strcmp(rep->effect, "sensor_delay") == 0 && strcmp(rep->channel, "drum_speed_rpm") == 0);
    CHECK(fabs(rep->params[0] - 0.020) <= 0.002 + 1e-9);
    free_shifts(late, 3);

    // 4. A two-stage damper the library lacks: structured, unexplained: unknown.
    dct_measured *damper[3] = {0};
    make_shifts("damper", "damper_two_stage:knee_rad=0.03,stiffness_ratio=5", damper, 3);
    CHECK(dct_diagnose(f.model, damper, 3, &def, rep, err, sizeof err) == DCT_OK);
    printf("damper: verdict %s, gap %.1f -> %.1f -> %.1f\n", rep->effect, rep->gap_before, rep->gap_nuisance,
           rep->gap_after);
    CHECK(strcmp(rep->effect, "unknown") == 0);
    // With the re-fitted joint fit (--refit 3): an effect's re-fit may reach a nuisance basin the
    // nuisance-only fit missed; none is offered it too, so no effect is named for the basin alone.
    dct_diag_def refit = def;
    refit.refit_effects = 3;
    CHECK(dct_diagnose(f.model, damper, 3, &refit, rep, err, sizeof err) == DCT_OK);
    printf("damper, --refit 3: verdict %s, gap %.1f -> %.1f -> %.1f\n", rep->effect, rep->gap_before, rep->gap_nuisance,
           rep->gap_after);
    CHECK(strcmp(rep->effect, "unknown") == 0);
    free_shifts(damper, 3);

    // 5. The on-coming clutch's kiss point 0.3 bar below the controller's: a higher friction level
    // and a flatter fall absorb much of it, so the nuisance-only point bends (without --refit the
    // verdict is unknown); with the re-fitted joint fit the effect is named in the kiss family,
    // its offset within the 5-level grid's reach of -0.3 (levels -0.48, -0.24: docs/effects.md).
    dct_measured *kiss[3] = {0};
    make_shifts("kiss", "oncoming_kiss_offset:bar=-0.3", kiss, 3);
    CHECK(dct_diagnose(f.model, kiss, 3, &refit, rep, err, sizeof err) == DCT_OK);
    printf("kiss: verdict %s %.3g bar, share %.2f, gap %.1f -> %.1f -> %.1f\n", rep->effect, rep->params[0],
           rep->effect_share, rep->gap_before, rep->gap_nuisance, rep->gap_after);
    bool kiss_named = strcmp(rep->effect, "oncoming_kiss_offset") == 0 || strcmp(rep->effect, "kiss_offset") == 0;
    CHECK(kiss_named);
    CHECK(kiss_named && rep->params[0] >= -0.48 && rep->params[0] <= -0.24);
    // Named means it removed min_effect_share of the gap where it acts; over every block it
    // must still predict the held-out shifts better than the nuisance alone.
    CHECK(rep->effect_share > 0.0);
    // It is found by the re-fitted joint fit (the nuisance-only point bends to absorb the offset),
    // and none, offered the re-fit's basin, still predicts the held-out shifts worse.
    const dct_diag_candidate *kc = NULL;
    for (size_t k = 0; k < rep->candidate_count; ++k)
        if (strcmp(rep->candidates[k].name, rep->effect) == 0) kc = &rep->candidates[k];
    CHECK(kc && kc->refitted);
    free_shifts(kiss, 3);

    // 6. A re-fit must not name an effect its own re-fit fits worse: the independent plant's
    // healthy final-stage car (dev1 d02, two shifts) is bent, and thermal_friction's re-fit ends
    // with a worse all-shift fit than its linearised plan (and than none) yet a 1.5 % better
    // held-out gap; kept, it was named. A re-fit that fits worse keeps the linearised plan, and
    // the verdict stays what it is without --refit (unknown).
    dct_measured *healthy[2] = {0};
    for (unsigned j = 0; j < 2; ++j) {
        char csv[600];
        snprintf(csv, sizeof csv, "%s/../shared/validation/independent-plant/dev1/d02/shift%u.csv", DCTCAL_SOURCE_DIR,
                 j + 1);
        CHECK(dct_measured_load(csv, &healthy[j], err, sizeof err) == DCT_OK);
    }
    if (healthy[0] && healthy[1]) {
        CHECK(dct_diagnose(f.model, healthy, 2, &refit, rep, err, sizeof err) == DCT_OK);
        printf("dev1 d02 (healthy), 2 shifts, --refit 3: verdict %s\n", rep->effect);
        CHECK(strcmp(rep->effect, "thermal_friction") != 0);
        CHECK(strcmp(rep->effect, "unknown") == 0);
    }
    for (unsigned j = 0; j < 2; ++j) dct_measured_free(healthy[j]);

    // 7. Bad measured files: a clear message naming the problem.
    char path[400];
    snprintf(path, sizeof path, "%s/missing_sidecar.csv", dir);
    FILE *fp = fopen(path, "w");
    fprintf(fp, "time_s,engine_speed_rpm\n0,1\n");
    fclose(fp);
    dct_measured *bad = NULL;
    CHECK(dct_measured_load(path, &bad, err, sizeof err) != DCT_OK);
    CHECK(bad == NULL);
    free(rep);
    dct_model_destroy(f.model);
    dct_problem_free(f.problem);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return check_report("test_diagnose");
}
