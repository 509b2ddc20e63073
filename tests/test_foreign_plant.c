// SPDX-License-Identifier: MIT
/// The foreign plant of the blind check (docs/blindtest.md): a variant differs from the
/// nominal plant by what its truth file says, the same seed makes the same bytes, every drawn
/// variant is a healthy car that starts and shifts, and the command lines refuse bad values.
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "cli_run.h"
#include "dctcal/measured.h"
#include "dctcal/problem.h"
#include "dctcal/synth.h"
#include "dctcal/variant.h"

#define PROBLEM "problems/sedan_dct6.yaml"

static char tmpdir[512];
static dct_problem *nominal;

static int body_of(const char *name)
{
    for (unsigned i = 0; i < nominal->body_count; ++i) {
        if (strcmp(nominal->bodies[i].name, name) == 0) return (int)i;
    }
    return -1;
}

/// Synthesises PREFIX (in tmpdir) with variant v (NULL: the own plant), no noise unless `noise`.
static bool synth(const char *name, const dct_plant_variant *v, double noise_rpm, double rise_rate, double max_pressure)
{
    dct_synth_def d = dct_synth_def_default();
    d.variant = v;
    d.noise_rpm = noise_rpm;
    d.fidelity = DCT_FIDELITY_FAST;
    d.rise_rate_bar_per_s = rise_rate;
    d.max_pressure_bar = max_pressure;
    char prefix[700], err[512];
    snprintf(prefix, sizeof prefix, "%s/%s", tmpdir, name);
    dct_status st = dct_synth_write(PROBLEM, &d, prefix, err, sizeof err);
    if (st != DCT_OK) fprintf(stderr, "synth %s: %s\n", name, err);
    return st == DCT_OK;
}

static json_t *truth_of(const char *name)
{
    char path[700];
    snprintf(path, sizeof path, "%s/%s.truth.json", tmpdir, name);
    return cli_read_json(path);
}

static dct_measured *recording_of(const char *name)
{
    char path[700], err[512];
    snprintf(path, sizeof path, "%s/%s.csv", tmpdir, name);
    dct_measured *m = NULL;
    if (dct_measured_load(path, &m, err, sizeof err) != DCT_OK) fprintf(stderr, "%s\n", err);
    return m;
}

/// Inertia-phase duration t_sync - t_inertia_start of a synthesised shift (s), NAN if absent.
static double inertia_phase_s(const char *name)
{
    json_t *t = truth_of(name);
    const json_t *sh = t ? json_object_get(t, "shift") : NULL;
    double d = sh ? cli_json_number(sh, "t_sync_s") - cli_json_number(sh, "t_inertia_start_s") : NAN;
    json_decref(t);
    return d;
}

/// The identity variant is the own plant (same bytes); more input-side inertia (engine and drum,
/// what the on-coming clutch must slow down) makes the inertia phase longer at the same clutch
/// capacity, less makes it shorter.
static void inertia_error_should_show_in_the_inertia_phase(void)
{
    dct_plant_variant v;
    dct_plant_variant_identity(nominal, &v);
    CHECK(synth("own", NULL, 0.0, 20.0, 5.5) && synth("identity", &v, 0.0, 20.0, 5.5));
    char a[700], b[700];
    snprintf(a, sizeof a, "%s/own.csv", tmpdir);
    snprintf(b, sizeof b, "%s/identity.csv", tmpdir);
    size_t na = 0, nb = 0;
    char *ta = cli_read_text(a, &na), *tb = cli_read_text(b, &nb);
    CHECK(ta && tb && na == nb && memcmp(ta, tb, na) == 0);
    free(ta);
    free(tb);
    const int engine = body_of("engine"), drum = body_of("drum");
    CHECK(engine >= 0 && drum >= 0);
    double nominal_s = inertia_phase_s("identity");
    const double factors[2] = {0.85, 1.15};
    const char *names[2] = {"lighter", "heavier"};
    double phase_s[2];
    for (int k = 0; k < 2; ++k) {
        dct_plant_variant w = v;
        w.inertia_factor[engine] = w.inertia_factor[drum] = factors[k];
        CHECK(synth(names[k], &w, 0.0, 20.0, 5.5));
        phase_s[k] = inertia_phase_s(names[k]);
        json_t *t = truth_of(names[k]);
        const json_t *f = t ? cli_json_find(t, "inertia_factor") : NULL;
        CHECK(f && cli_json_number(f, "engine") == factors[k] && cli_json_number(f, "drum") == factors[k]);
        json_decref(t);
    }
    printf("inertia phase: %.4f s (J_in x0.85), %.4f s (nominal), %.4f s (x1.15)\n", phase_s[0], nominal_s, phase_s[1]);
    CHECK(isfinite(nominal_s) && phase_s[0] < nominal_s && nominal_s < phase_s[1]);
}

/// A speed-sensor gain shows as that ratio in its recorded channel (noise and every other
/// difference off), and leaves the other channels as they were; the piston path makes the
/// applied on-coming pressure trail its ramp by rate x time constant (a first-order lag of a
/// ramp), which the TCU's command does not show.
static void sensor_gain_and_piston_path_should_show_as_stated(void)
{
    dct_plant_variant v;
    dct_plant_variant_identity(nominal, &v);
    v.speed_gain[DCT_VARIANT_EVEN_HUB] = 1.004;
    CHECK(synth("gain", &v, 0.0, 20.0, 5.5));
    dct_measured *ref = recording_of("identity"), *g = recording_of("gain");
    CHECK(ref && g && ref->sample_count == g->sample_count);
    size_t compared = 0;
    for (size_t i = 0; ref && g && i < ref->sample_count && i < g->sample_count; ++i) {
        // %.6f of a speed above 500 rpm: the ratio to 1e-8.
        if (fabs(ref->even_hub_speed_rpm[i]) > 500.0) {
            CHECK_NEAR(g->even_hub_speed_rpm[i] / ref->even_hub_speed_rpm[i], 1.004, 1e-8);
            ++compared;
        }
        CHECK(g->odd_hub_speed_rpm[i] == ref->odd_hub_speed_rpm[i] &&
              g->engine_speed_rpm[i] == ref->engine_speed_rpm[i]);
    }
    CHECK(compared > 100);
    dct_measured_free(g);

    const double tau_s = 0.005, rate = 20.0;
    dct_plant_variant_identity(nominal, &v);
    v.piston_fill_s = v.piston_release_s = tau_s;
    CHECK(synth("piston", &v, 0.0, rate, 5.5));
    dct_measured *p = recording_of("piston");
    json_t *t = truth_of("piston");
    const json_t *sh = t ? json_object_get(t, "shift") : NULL;
    CHECK(p && sh && p->even_pressure_bar && p->even_pressure_cmd_bar);
    if (p && sh && p->even_pressure_bar && p->even_pressure_cmd_bar) {
        // The torque-phase ramp: from the end of the fill plus 10 tau (the lag's transient gone, the
        // recorder's filter settled) to the inertia phase.
        double from = cli_json_number(sh, "t_command_s") + nominal->shift->fill_time_s + 0.03,
               to = cli_json_number(sh, "t_inertia_start_s");
        double sum = 0.0;
        size_t n = 0;
        for (size_t i = 0; i < p->sample_count; ++i) {
            if (p->time_s[i] >= from && p->time_s[i] <= to && p->even_pressure_cmd_bar[i] < 5.5 - 0.2) {
                sum += p->even_pressure_cmd_bar[i] - p->even_pressure_bar[i];
                ++n;
            }
        }
        printf("piston path: applied pressure trails the ramp by %.4f bar over %zu samples (rate x tau %.4f)\n",
               n ? sum / (double)n : NAN, n, rate * tau_s);
        CHECK(n >= 10);
        CHECK_NEAR(sum / (double)(n ? n : 1), rate * tau_s, 0.1 * rate * tau_s);
    }
    json_decref(t);
    dct_measured_free(p);
    dct_measured_free(ref);
}

/// The same variant seed gives the same bytes; another seed another car.
static void same_seed_should_give_identical_recordings(void)
{
    dct_plant_variant v7, v7b, v8;
    CHECK(dct_plant_variant_draw(nominal, 7, &v7) == DCT_OK && dct_plant_variant_draw(nominal, 7, &v7b) == DCT_OK &&
          dct_plant_variant_draw(nominal, 8, &v8) == DCT_OK);
    CHECK(memcmp(&v7, &v7b, sizeof v7) == 0);
    CHECK(synth("s7a", &v7, 2.0, 20.0, 5.5) && synth("s7b", &v7b, 2.0, 20.0, 5.5) && synth("s8", &v8, 2.0, 20.0, 5.5));
    const char *ext[3] = {"csv", "json", "truth.json"};
    for (int e = 0; e < 3; ++e) {
        char a[700], b[700], c[700];
        snprintf(a, sizeof a, "%s/s7a.%s", tmpdir, ext[e]);
        snprintf(b, sizeof b, "%s/s7b.%s", tmpdir, ext[e]);
        snprintf(c, sizeof c, "%s/s8.%s", tmpdir, ext[e]);
        size_t na = 0, nb = 0, nc = 0;
        char *ta = cli_read_text(a, &na), *tb = cli_read_text(b, &nb), *tc = cli_read_text(c, &nc);
        CHECK(ta && tb && na == nb && memcmp(ta, tb, na) == 0);
        if (e != 1) CHECK(tc && (nc != na || memcmp(ta, tc, na) != 0)); // the sidecar holds no plant
        free(ta);
        free(tb);
        free(tc);
    }
    json_t *t = truth_of("s7a");
    const json_t *pl = t ? json_object_get(t, "plant") : NULL;
    CHECK(pl && strcmp(cli_json_string(pl, "mode"), "foreign") == 0 && cli_json_number(pl, "variant_seed") == 7.0);
    // The truth file writes 10 significant digits: each value to 1e-9 of itself.
    CHECK(pl && fabs(cli_json_number(pl, "piston_fill_s") / v7.piston_fill_s - 1.0) < 1e-9 &&
          fabs(cli_json_number(pl, "torque_report_gain") / v7.torque_report_gain - 1.0) < 1e-9);
    const json_t *lump = pl ? json_object_get(pl, "lump_fraction") : NULL;
    CHECK(lump && fabs(cli_json_number(lump, nominal->shafts[0].name) - v7.lump_fraction[0]) <=
                      1e-9 * fabs(v7.lump_fraction[0]));
    json_decref(t);
}

/// Every drawn value lies in its documented range (docs/blindtest.md), and every variant of 20
/// seeds starts (the initial state solves: synth succeeds) and synchronises within the
/// problem's max_shift_time_s, at the corners of the blind check's operating points.
static void every_variant_should_start_and_shift(void)
{
    for (uint64_t seed = 1; seed <= 20; ++seed) {
        dct_plant_variant v;
        CHECK(dct_plant_variant_draw(nominal, seed, &v) == DCT_OK);
        CHECK(v.seed == seed);
        for (unsigned i = 0; i < v.body_count; ++i) CHECK(fabs(v.inertia_factor[i] - 1.0) <= 0.2);
        for (unsigned i = 0; i < v.shaft_count; ++i) {
            CHECK(v.stiffness_factor[i] >= 1.0 / 3.0 && v.stiffness_factor[i] <= 3.0);
            CHECK(fabs(v.shaft_damping_factor[i] - 1.0) <= 0.2 && fabs(v.lump_fraction[i]) <= 0.3);
        }
        for (unsigned i = 0; i < v.mesh_count; ++i)
            CHECK(v.mesh_damping_ratio[i] >= 0.04 && v.mesh_damping_ratio[i] <= 0.12);
        CHECK(fabs(v.friction_factor[0] - 1.0) <= 0.2 && v.damping_scale >= 0.7 && v.damping_scale <= 1.4);
        CHECK(v.piston_fill_s >= 0.001 && v.piston_fill_s <= 0.006 && v.piston_release_s >= 0.002 &&
              v.piston_release_s <= 0.012);
        for (int k = 0; k < DCT_VARIANT_SPEED_COUNT; ++k) CHECK(fabs(v.speed_gain[k] - 1.0) <= 0.005);
        CHECK(fabs(v.torque_report_gain - 1.0) <= 0.05);
        const double rise = seed % 2 ? 12.0 : 32.0, pmax = (seed / 2) % 2 ? 4.5 : 6.5;
        char name[32];
        snprintf(name, sizeof name, "v%02u", (unsigned)seed);
        CHECK(synth(name, &v, 2.0, rise, pmax));
        json_t *t = truth_of(name);
        const json_t *sh = t ? json_object_get(t, "shift") : NULL;
        CHECK(sh && json_is_true(json_object_get(sh, "synchronised")));
        double shift_s = sh ? cli_json_number(sh, "t_sync_s") - cli_json_number(sh, "t_command_s") : NAN;
        if (!(shift_s <= nominal->shift->max_shift_time_s))
            fprintf(stderr, "variant %u: shift %.3f s\n", (unsigned)seed, shift_s);
        CHECK(shift_s <= nominal->shift->max_shift_time_s);
        json_decref(t);
    }
}

/// Bad --plant and --variant-seed values, and the combinations they exclude, exit 2 naming the
/// option, before anything is written.
static void bad_plant_options_should_exit_2(void)
{
    static const struct {
        const char *args, *message;
    } cases[] = {
        {"synth " PROBLEM " --plant alien", "--plant 'alien': expected own or foreign"},
        {"synth " PROBLEM " --plant ''", "--plant '': expected own or foreign"},
        {"synth " PROBLEM " --plant foreign --variant-seed -1", "--variant-seed '-1': expected a whole number"},
        {"synth " PROBLEM " --plant foreign --variant-seed 1.5", "--variant-seed '1.5': expected a whole number"},
        {"synth " PROBLEM " --plant foreign --variant-seed 99999999999999999999",
         "--variant-seed '99999999999999999999'"},
        {"synth " PROBLEM " --variant-seed 3", "--variant-seed: only with --plant foreign"},
        {"synth " PROBLEM " --plant own --variant-seed 3", "--variant-seed: only with --plant foreign"},
        {"synth " PROBLEM " --plant foreign --perturb 0.05", "--perturb: not with --plant foreign"},
        {"blindtest " PROBLEM " --plant Foreign", "--plant 'Foreign': expected own or foreign"},
        {"blindtest " PROBLEM " --plant foreign --perturb 0.05", "--perturb: not with --plant foreign"},
        {"blindtest " PROBLEM " --plant foreign --variant-seed 3", "unknown option --variant-seed"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        char out[4096];
        int rc = cli_runf(out, sizeof out, "%s %s --out %s/cl%zu/x", DCTCAL_BINARY, cases[k].args, tmpdir, k);
        if (rc != 2) fprintf(stderr, "  %s -> exit %d: %s\n", cases[k].args, rc, out);
        CHECK(rc == 2);
        CHECK_STR_CONTAINS(out, cases[k].message);
        char dir[700];
        snprintf(dir, sizeof dir, "%s/cl%zu", tmpdir, k);
        CHECK(!cli_exists(dir));
    }
    // The command line itself: a foreign synth writes its truth with the variant's seed.
    char out[4096], truth[700];
    CHECK(cli_runf(out, sizeof out,
                   "%s synth %s --plant foreign --variant-seed 42 --fidelity fast --quiet --out %s/c42", DCTCAL_BINARY,
                   PROBLEM, tmpdir) == 0);
    snprintf(truth, sizeof truth, "%s/c42.truth.json", tmpdir);
    json_t *t = cli_read_json(truth);
    const json_t *pl = t ? json_object_get(t, "plant") : NULL;
    CHECK(pl && cli_json_number(pl, "variant_seed") == 42.0);
    json_decref(t);
}

int main(void)
{
    CHECK(cli_temp_dir(tmpdir, sizeof tmpdir, "foreign_plant"));
    dct_problem_error perr;
    CHECK(dct_problem_load(PROBLEM, &nominal, &perr) == DCT_OK);
    if (!nominal) return check_report("test_foreign_plant");
    inertia_error_should_show_in_the_inertia_phase();
    sensor_gain_and_piston_path_should_show_as_stated();
    same_seed_should_give_identical_recordings();
    every_variant_should_start_and_shift();
    bad_plant_options_should_exit_2();
    dct_problem_free(nominal);
    cli_remove_tree(tmpdir);
    return check_report("test_foreign_plant");
}
