// SPDX-License-Identifier: MIT
/// Honest synchronisation and the metrics that separate the phenomena (docs/metrics.md):
/// the sync rule on constructed slip histories, the phenomenon metrics on synthetic traces
/// with closed-form answers, and the rule on real runs of the default problem at the paper's
/// 3x3 levels x 3 stages (full fidelity, shared through a static cache).
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dctcal/calibrate.h"
#include "dctcal/metrics.h"
#include "metrics/filter.h"
#include "sim/sync.h"
#include "sim_fixture.h"

#define PI  3.14159265358979323846
#define RPM (PI / 30.0)

/* ---- the sync rule on constructed slip histories ------------------------ */

/// Feeds a drive-sense slip history (rpm) sampled every dt to a tracker the way the
/// simulator does: inside = 0 <= s <= band, then the dwell's time event when it is due.
static void feed(dct_sync_tracker *z, const double *s_rpm, size_t n, double t0, double dt)
{
    for (size_t i = 0; i < n; ++i) {
        double t = t0 + (double)i * dt;
        double due = dct_sync_next_event(z);
        if (due <= t) {
            dct_sync_confirm(z, due); /* the time event comes before the next sample */
        }
        bool in = s_rpm[i] >= 0.0 && s_rpm[i] <= 50.0;
        dct_sync_observe(z, t, in, s_rpm[i] * RPM, s_rpm[i] < 0.0);
    }
}

static void sync_should_refuse_a_stay_shorter_than_the_dwell(void)
{
    /* 1000 rpm falling at 1960 rpm/s (below 50 rpm from t = 0.4847 s), held at 20 rpm to
       t = 0.6 s, then back out at 200 rpm: one stay of 0.115 s < 0.2 s, not synchronised. */
    enum {
        n = 2000
    };
    static double s[n];
    const double dt = 1e-3;
    for (int i = 0; i < n; ++i) {
        double t = i * dt;
        s[i] = t < 0.5 ? 1000.0 - 1960.0 * t : t < 0.6 ? 20.0 : 200.0;
    }
    dct_sync_tracker z;
    dct_sync_init(&z, 50.0 * RPM, 0.2);
    dct_sync_arm(&z, 0.0);
    feed(&z, s, n, 0.0, dt);
    dct_sync_give_up(&z, n * dt);
    CHECK(!z.confirmed);
    CHECK(isnan(z.t_sync_s));
    CHECK(z.entries == 1 && z.exits == 1);
    CHECK_NEAR(z.longest_stay_s, 0.6 - 0.485, 1e-12); /* first sample inside: 0.485 s */
    char why[384];
    dct_sync_reason(&z, 0, 2.0, why, sizeof why);
    CHECK_STR_CONTAINS(why, "entered the 50 rpm band 1 times but never stayed 0.2 s");
}

static void sync_should_confirm_a_stay_of_the_dwell_at_its_entry(void)
{
    /* Same approach, then held at 20 rpm: synchronised with t_sync at the entry. The entry
       is the first sample with s <= 50 rpm: 1000 - 1960 t <= 50 at t >= 0.48469 s. */
    enum {
        n = 2000
    };
    static double s[n];
    const double dt = 1e-3;
    for (int i = 0; i < n; ++i) {
        double t = i * dt;
        s[i] = t < 0.5 ? fmax(1000.0 - 1960.0 * t, 20.0) : 20.0;
    }
    dct_sync_tracker z;
    dct_sync_init(&z, 50.0 * RPM, 0.2);
    dct_sync_arm(&z, 0.0);
    feed(&z, s, n, 0.0, dt);
    CHECK(z.confirmed);
    CHECK_NEAR(z.t_sync_s, 0.485, 1e-12);
    char why[384] = "x";
    dct_sync_reason(&z, 0, 2.0, why, sizeof why);
    CHECK(why[0] == '\0');
}

static void sync_should_count_a_reversal_as_outside(void)
{
    /* In the band 0.15 s, reversed (hub overtakes the drum) for 5 ms, back in for 0.15 s:
       two stays of 0.15 s, neither is 0.2 s. */
    enum {
        n = 400
    };
    static double s[n];
    const double dt = 1e-3;
    for (int i = 0; i < n; ++i) {
        s[i] = i < 150 ? 10.0 : i < 155 ? -30.0 : i < 305 ? 10.0 : 400.0;
    }
    dct_sync_tracker z;
    dct_sync_init(&z, 50.0 * RPM, 0.2);
    dct_sync_arm(&z, 0.0);
    feed(&z, s, n, 0.0, dt);
    dct_sync_give_up(&z, n * dt);
    CHECK(!z.confirmed);
    CHECK(z.entries == 2 && z.reversals == 1);
    CHECK_NEAR(z.t_first_reversal_s, 0.150, 1e-12);
    char why[384];
    dct_sync_reason(&z, 3, 2.0, why, sizeof why);
    CHECK_STR_CONTAINS(why, "slip reversal at t = 0.1500 s");
}

static void sync_should_say_when_the_band_was_never_reached(void)
{
    enum {
        n = 100
    };
    static double s[n];
    for (int i = 0; i < n; ++i) {
        s[i] = 400.0 + fabs(i - 60.0); /* minimum 400 rpm at i = 60 */
    }
    dct_sync_tracker z;
    dct_sync_init(&z, 50.0 * RPM, 0.2);
    dct_sync_arm(&z, 0.0);
    feed(&z, s, n, 1.0, 0.01);
    dct_sync_give_up(&z, 2.0);
    char why[384];
    dct_sync_reason(&z, 0, 2.0, why, sizeof why);
    CHECK_STR_CONTAINS(why, "never entered the 50 rpm band within 2 s (minimum 400 rpm at t = 1.6000 s)");
}

/* ---- phenomenon metrics on a synthetic trace ---------------------------- */

enum {
    COL_TIME,
    COL_ENGINE,
    COL_ODD_HUB,
    COL_EVEN_HUB,
    COL_ODD_SLIP,
    COL_ODD_TORQUE,
    COL_EVEN_SLIP,
    COL_EVEN_TORQUE,
    COL_MESH_A,
    COL_MESH_B,
    COL_MESH_C,
    COL_MESH_D,
    COL_ENGINE_TORQUE,
    COL_VEHICLE,
    COL_COUNT
};

typedef struct synth {
    dct_model model;
    dct_model_body bodies[3];
    dct_model_clutch clutches[2];
    dct_model_mesh meshes[4];
    dct_sim_result result;
    dct_sim_event events[2];
} synth;

static const double S_DT = 2e-4; /* the sedan's output grid */
static const double S_CMD = 0.3, S_SYNC = 0.9, S_AMP = 1.75;
/* The record runs past the shuffle window by the settling time of the 1.5 Hz zero-phase
   section, ln(100) / (zeta w_c) = 4.6 / (0.707 x 2 pi x 1.5 Hz) = 0.69 s, so its end
   transient is below 1 % inside the window (docs/metrics.md: a real run ends at the
   window's end, where it is not). */
static const double S_END = 0.9 + 0.5 + 0.7;

/// Mean load of the meshes c and d: `base` N, ramping linearly over [0.35, 0.45] s to a 4 kN
/// plateau (the inertia-phase bump) and back to `base` over [0.55, 0.65] s.
static double mesh_load(double t, double base)
{
    double up = fmin(fmax((t - 0.35) / 0.1, 0.0), 1.0), down = fmin(fmax((t - 0.55) / 0.1, 0.0), 1.0);
    return base + (4000.0 - base) * (up - down);
}

/// The even (on-coming) hub: a 100 Hz sine of amplitude A and a 4 Hz sine of 10 A on a
/// ramp; the torques tell the handover story of the test below.
static void synth_row(int k, double *row)
{
    double t = k * S_DT;
    row[COL_TIME] = t;
    row[COL_ENGINE] = 2500.0;
    /* The odd hub: -500 rpm before t = 0.1 s (before the command: outside the window), a
       10 ms (50-sample) dip to -143 rpm from k = 5000 (t = 1.0 s, inside it). */
    row[COL_ODD_HUB] = k < 500 ? -500.0 : (k >= 5000 && k < 5050) ? -143.0 : 2500.0;
    row[COL_EVEN_HUB] =
        1400.0 + 80.0 * t + S_AMP * sin(2.0 * PI * 100.0 * t + 0.3) + 10.0 * S_AMP * sin(2.0 * PI * 4.0 * t + 1.1);
    row[COL_EVEN_SLIP] = t < S_SYNC ? -(1000.0 - 1000.0 * (t - S_CMD) / (S_SYNC - S_CMD)) : 0.0;
    /* Handover: before the command the off-going carries -100 N m (sigma = -1); it falls
       linearly to 0 over [0.3, 0.4] s while the two together carry -100, except a flat
       dip to -60 over [0.33, 0.38] s; then a tie-up of +15 N m with 200 rpm of slip until
       it opens at 0.45 s. */
    double off = -100.0, sum = -100.0;
    row[COL_ODD_SLIP] = 0.0;
    if (k >= 1500 && k < 2000) {
        off = -100.0 + 100.0 * (k - 1500) / 500.0;
        sum = (k >= 1650 && k < 1900) ? -60.0 : -100.0;
    } else if (k >= 2000 && k < 2250) {
        off = 15.0;
        row[COL_ODD_SLIP] = 200.0;
    } else if (k >= 2250) {
        off = 0.0;
    }
    row[COL_ODD_TORQUE] = off;
    row[COL_EVEN_TORQUE] = k >= 1500 ? sum - off : 0.0;
    row[COL_ENGINE_TORQUE] = 130.0;
    row[COL_MESH_A] = 1000.0 + 800.0 * cos(2.0 * PI * 100.0 * t);
    row[COL_MESH_B] = 500.0;
    row[COL_MESH_C] = mesh_load(t, 1200.0) + 1500.0 * cos(2.0 * PI * 100.0 * t);
    row[COL_MESH_D] = mesh_load(t, 800.0) + 1000.0 * cos(2.0 * PI * 100.0 * t);
    /* The vehicle: 1 m/s^2 plus a Gaussian shunt of 3 m/s^2 at t = 0.6 s (width 50 ms), so
       v = 20 km/h + 3.6 (t + 3 w sqrt(pi)/2 (erf((t - 0.6)/w) + erf(0.6/w))). */
    const double w = 0.05;
    row[COL_VEHICLE] = 20.0 + 3.6 * (t + 3.0 * w * sqrt(PI) / 2.0 * (erf((t - 0.6) / w) + erf(0.6 / w)));
}

static void synth_init(synth *sx)
{
    memset(sx, 0, sizeof *sx);
    dct_model *m = &sx->model;
    m->solver.output_interval_s = S_DT;
    m->metrics.stick_slip_hysteresis_radps = 1.0;
    m->metrics.self_excitation_highpass_hz = 25.0;
    m->metrics.self_excitation_window_s = 0.1;
    m->metrics.shuffle_band_hz[0] = 1.5;
    m->metrics.shuffle_band_hz[1] = 12.0;
    m->metrics.shuffle_window_s = 0.5;
    m->metrics.mesh_average_window_s = 0.05;
    m->shift.post_shift_time_s = 0.3;
    const char *bodies[3] = {"drum", "odd_hub", "even_hub"};
    for (int i = 0; i < 3; ++i) snprintf(sx->bodies[i].name, DCT_NAME_MAX, "%s", bodies[i]);
    snprintf(sx->clutches[0].name, DCT_NAME_MAX, "odd");
    sx->clutches[0].a = 0;
    sx->clutches[0].b = 1;
    snprintf(sx->clutches[1].name, DCT_NAME_MAX, "even");
    sx->clutches[1].a = 0;
    sx->clutches[1].b = 2;
    sx->clutches[1].lock_tolerance_radps = 0.5;
    snprintf(sx->meshes[0].name, DCT_NAME_MAX, "ma");
    snprintf(sx->meshes[1].name, DCT_NAME_MAX, "mb");
    snprintf(sx->meshes[2].name, DCT_NAME_MAX, "mc");
    snprintf(sx->meshes[3].name, DCT_NAME_MAX, "md");
    m->body_count = 3;
    m->clutch_count = 2;
    m->mesh_count = 4;
    m->bodies = sx->bodies;
    m->clutches = sx->clutches;
    m->meshes = sx->meshes;
    m->engine_body = 0;
    m->vehicle_body = -1;
    m->off_going_clutch = 0;
    m->on_coming_clutch = 1;

    const char *names[COL_COUNT] = {"time_s",           "engine_speed_rpm", "odd_hub_speed_rpm", "even_hub_speed_rpm",
                                    "odd_slip_rpm",     "odd_torque_nm",    "even_slip_rpm",     "even_torque_nm",
                                    "ma_mesh_force_n",  "mb_mesh_force_n",  "mc_mesh_force_n",   "md_mesh_force_n",
                                    "engine_torque_nm", "vehicle_speed_kmh"};
    dct_trace *tr = dct_trace_create(COL_COUNT, names, 11000);
    double row[COL_COUNT];
    for (int k = 0; k * S_DT <= S_END + 1e-12; ++k) {
        synth_row(k, row);
        dct_trace_append(tr, row);
    }
    dct_sim_result *r = &sx->result;
    r->status = DCT_OK;
    r->trace = tr;
    r->t_command_s = S_CMD;
    r->t_inertia_start_s = 0.45;
    r->t_sync_s = S_SYNC;
    r->t_end_s = S_END;
    r->synchronised = true;
    sx->events[0] = (dct_sim_event){0.45, 0, DCT_CLUTCH_LOCKED, DCT_CLUTCH_FREE, 0.0, 0.0};
    sx->events[1] = (dct_sim_event){1.1, 1, DCT_CLUTCH_LOCKED, DCT_CLUTCH_SLIP_FWD, 0.0, 0.0};
    r->events = sx->events;
    r->event_count = 1;
}

/// The local factor and the separations of the four synthetic meshes (window [0.3, 1.2] s,
/// every sample of it has its whole 251-sample average on the record).
static void mesh_local_should_match_closed_forms(const dct_metrics *m)
{
    /* The centred average of cos(w t) over N = 251 samples is d cos(w t), d the signed
       Dirichlet kernel (-0.004 here); the average of the linear ramps is exact, and away from
       their kinks (> 25 ms) the average of a mesh is M + A d cos. F/MA = (M + A c)/(M + A d c)
       grows with c, so it is largest at c = 1 (on the grid every 50 samples). */
    double wdt = 2.0 * PI * 100.0 * S_DT, big_n = 251.0;
    double d = sin(big_n * wdt / 2.0) / (big_n * sin(wdt / 2.0)), ad = fabs(d);
    CHECK(d < 0.0 && ad < 0.005);
    /* ma: 1000 + 800 cos, loaded throughout: 1800/(1000 - 800|d|) at c = 1, above its
       peak-over-peak factor 1800/(1000 + 800|d|); never reverses. mb: constant. */
    CHECK_NEAR(m->mesh_local_factor[0], 1800.0 / (1000.0 - 800.0 * ad), 1e-9);
    CHECK(m->mesh_separations[0] == 0);
    CHECK_NEAR(m->mesh_local_factor[1], 1.0, 1e-12);
    CHECK(m->mesh_separations[1] == 0);
    /* mc: 1200 N with 1500 N of 100 Hz, and the 4 kN bump. Peak over peak: 5500 on the
       plateau over its largest mean 4000 + 1500|d| = 1.37, under 2, while at the low mean
       load the force reverses every period. Loaded everywhere (1200 - 6 > 0.25 x 4006). The
       local factor is the low load's 2700/(1200 - 1500|d|) = 2.26: the ramps (larger M) and
       the plateau's concave kinks (MA >= 4000 - 175) give less. */
    CHECK_NEAR(m->mesh_dynamic_factor[2], 5500.0 / (4000.0 + 1500.0 * ad), 1e-9);
    CHECK_NEAR(m->mesh_local_factor[2], 2700.0 / (1200.0 - 1500.0 * ad), 1e-9);
    CHECK(m->mesh_dynamic_factor[2] < 2.0 && m->mesh_local_factor[2] > 2.0);
    /* Separations of mc: F < 0 needs M < 1500 at a trough (t = 0.005 + 0.01 j); it leaves the
       flank 5.1 samples before each (cos = -0.8), inside the window for the first trough at
       0.305 s too. Troughs with M < 1500: 0.305-0.345 (5), 0.355 on the up ramp (M = 1340;
       0.365 has 1620), 0.645 on the down ramp, 0.655-1.195 (55): 62. */
    CHECK(m->mesh_separations[2] == 62);
    /* md: base 800 N, under a quarter of its peak mean (4000 + 1000|d|): its low-load ratio
       1800/(800 - 1000|d|) = 2.26 and its 60 reversals there are the rattle of an unloaded
       mesh and do not count. At loaded samples F = MA + 1000 c (1 - d) <= MA + 1000(1 + |d|), so
       the factor is at most 1 + 1000(1 + |d|)/thr; a loaded reversal needs MA in
       [thr, 1000(1 + |d|)], 3 N wide, under one sample (5.8 N) of each 32 kN/s ramp: <= 2. */
    double thr = 0.25 * (4000.0 + 1000.0 * ad);
    CHECK_NEAR(m->mesh_dynamic_factor[3], 5000.0 / (4000.0 + 1000.0 * ad), 1e-9);
    CHECK(m->mesh_local_factor[3] <= 1.0 + 1000.0 * (1.0 + ad) / thr + 1e-12);
    CHECK(m->mesh_local_factor[3] < 1800.0 / (800.0 - 1000.0 * ad));
    CHECK(m->mesh_separations[3] >= 0 && m->mesh_separations[3] <= 2);
    CHECK_NEAR(m->mesh_local_factor_max, m->mesh_local_factor[2], 0.0);
    fprintf(stderr, "mesh local factors %.6f %.6f %.6f %.6f, separations %d %d %d %d\n", m->mesh_local_factor[0],
            m->mesh_local_factor[1], m->mesh_local_factor[2], m->mesh_local_factor[3], m->mesh_separations[0],
            m->mesh_separations[1], m->mesh_separations[2], m->mesh_separations[3]);
}

static void phenomena_should_match_closed_forms_on_a_synthetic_trace(void)
{
    synth sx;
    synth_init(&sx);
    dct_metrics m;
    CHECK(dct_metrics_compute(&sx.model, &sx.result, &m) == DCT_OK);

    /* Self-excitation: sqrt2 x RMS of the 25 Hz high-pass over [t_sync - 0.1, t_sync] (10
       periods of 100 Hz): A times the zero-phase gain |H(100 Hz)|^2. The 4 Hz sine leaks
       through with 10 A |H(4 Hz)|^2 = 0.0066 A, the bound of the tolerance. */
    double g100 = dct_filter_zero_phase_gain(DCT_FILTER_HIGHPASS, 25.0, S_DT, 100.0);
    double leak4 = 10.0 * dct_filter_zero_phase_gain(DCT_FILTER_HIGHPASS, 25.0, S_DT, 4.0);
    CHECK(g100 > 0.99 && leak4 < 0.01);
    CHECK_NEAR(m.self_excitation_rpm / S_AMP, g100, leak4 + 1e-3);
    CHECK_NEAR(m.self_excitation_rpm / S_AMP, 1.0, 0.03); /* the design's +-3 % */

    /* Vehicle shunt: before the command the Gaussian is 3 exp(-36) ~ 0, so exactly 1 m/s^2;
       the peak is 1 + 3 less the centred difference's error a'' h^2 / 6 = 2400 (5 ms)^2 / 6
       = 0.01 m/s^2. */
    CHECK_NEAR(m.vehicle_accel_before_mps2, 1.0, 1e-6);
    CHECK_NEAR(m.vehicle_accel_peak_mps2, 4.0 - 0.01, 2e-3);

    /* Shuffle: half peak-to-peak of the 1.5-12 Hz band over [t_sync, t_sync + 0.5] (2
       periods of 4 Hz): 10 A |H_hp(4)|^2 |H_lp(4)|^2; the 100 Hz sine leaks with
       A |H_lp(100)|^2 on each side; the rest of the tolerance (1 %) is the end transient
       left after the settling time (S_END). */
    double g4 = dct_filter_zero_phase_gain(DCT_FILTER_HIGHPASS, 1.5, S_DT, 4.0) *
                dct_filter_zero_phase_gain(DCT_FILTER_LOWPASS, 12.0, S_DT, 4.0);
    double leak100 = dct_filter_zero_phase_gain(DCT_FILTER_LOWPASS, 12.0, S_DT, 100.0) / 10.0;
    fprintf(stderr, "self_excitation %.6f A (gain %.6f), shuffle %.6f x 10A (gain %.6f)\n",
            m.self_excitation_rpm / S_AMP, g100, m.shuffle_rpm / (10.0 * S_AMP), g4);
    CHECK_NEAR(m.shuffle_rpm / (10.0 * S_AMP), g4, 2.0 * leak100 + 0.01 * g4);
    CHECK_NEAR(m.shuffle_rpm / (10.0 * S_AMP), 1.0, 0.05); /* the design's +-5 % */

    /* Handover: pre-shift share 100/130; in the dip the clutches carry 60/130: 0.6 exactly
       (a flat 50 ms dip survives the 10 ms average). */
    CHECK_NEAR(m.handover_share_min, 0.6, 1e-9);
    /* Tie-up: +15 N m against the pre-shift sense until the open event at 0.45 s; work
       15 N m x 200 rpm over the 249 grid intervals of [0.4, 0.4498] s. */
    CHECK_NEAR(m.tie_up_nm, 15.0, 1e-12);
    CHECK_NEAR(m.tie_up_j, 15.0 * 200.0 * RPM * 249 * S_DT, 1e-9);
    /* Mesh: 1000 + 800 cos(100 Hz): the 50 ms average is 1000 (5 whole periods), the peak
       1800 on the grid (50 samples a period): 1.8; a constant force: 1. */
    CHECK(m.mesh_count == 4);
    /* The average is over 2h+1 = 251 samples (50.2 ms), so the cosine leaves 800 D on it,
       D the Dirichlet kernel sin(N w dt / 2) / (N sin(w dt / 2)). */
    double wdt = 2.0 * PI * 100.0 * S_DT, big_n = 251.0;
    double dirichlet = fabs(sin(big_n * wdt / 2.0) / (big_n * sin(wdt / 2.0)));
    CHECK_NEAR(m.mesh_dynamic_factor[0], 1800.0 / (1000.0 + 800.0 * dirichlet), 1e-9);
    CHECK_NEAR(m.mesh_dynamic_factor[1], 1.0, 1e-12);
    CHECK_NEAR(m.mesh_dynamic_factor_max, m.mesh_dynamic_factor[0], 0.0);
    mesh_local_should_match_closed_forms(&m);
    /* The lowest hub speed in [t_command, window end] is the dip's -143 rpm, not the -500 rpm
       before the command. The dip's 50 samples all sit inside the 251-sample average of each
       of them, so the average there is 2500 - 2643 x 50/251 and the drop below it
       2643 x 201/251; elsewhere the odd hub is at 2500 >= its average, and the even hub's
       drop is at most its 4 Hz and 100 Hz ripple, 1.1 A (< 2 rpm). */
    CHECK_NEAR(m.min_hub_speed_rpm, -143.0, 0.0);
    CHECK_NEAR(m.hub_speed_dip_rpm, 2643.0 * 201.0 / 251.0, 1e-6);
    CHECK(m.slip_reversal == 0);
    sx.result.event_count = 2; /* a SLIP_FWD event after the off-going opened */
    CHECK(dct_metrics_compute(&sx.model, &sx.result, &m) == DCT_OK);
    CHECK(m.slip_reversal == 1);

    /* Not synchronised: no metric at all. */
    sx.result.synchronised = false;
    CHECK(dct_metrics_compute(&sx.model, &sx.result, &m) == DCT_OK);
    CHECK(isnan(m.self_excitation_rpm) && isnan(m.shuffle_rpm) && isnan(m.handover_share_min));
    CHECK(isnan(m.tie_up_nm) && isnan(m.mesh_dynamic_factor_max) && isnan(m.min_hub_speed_rpm));
    CHECK(isnan(m.mesh_local_factor_max) && isnan(m.hub_speed_dip_rpm));
    for (int g = 0; g < 4; ++g) CHECK(isnan(m.mesh_local_factor[g]) && m.mesh_separations[g] == -1);
    CHECK(isnan(m.hub_speed_std_rpm) && isnan(m.shift_time_s) && isnan(m.friction_loss_j));
    CHECK(m.slip_reversal == -1 && m.stick_slip_count == 0);
    dct_trace_destroy(sx.result.trace);
}

/* ---- the rule on real runs of the default problem ------------------------ */

enum {
    GRID_RUNS = 27
};
static const char *const stages[3] = {"early", "metaphase", "final"};
static const double rates[3] = {10.0, 20.0, 35.0};
static const double pressures[3] = {4.0, 5.5, 7.0};

typedef struct grid_cache {
    bool done;
    dct_problem *problem;
    dct_model *model;
    dct_sim_result *runs[GRID_RUNS];
    dct_status status[GRID_RUNS];
} grid_cache;

static grid_cache cache;

static void grid_load(void)
{
    if (cache.done) {
        return;
    }
    cache.done = true;
    dct_problem_error err;
    if (dct_problem_load(DCTCAL_SOURCE_DIR "/problems/sedan_dct6.yaml", &cache.problem, &err) != DCT_OK) {
        fprintf(stderr, "cannot load the default problem: %s\n", err.message);
        exit(2);
    }
    char msg[256];
    cache.model = dct_model_create(cache.problem, msg, sizeof msg);
    if (!cache.model) {
        fprintf(stderr, "cannot compile: %s\n", msg);
        exit(2);
    }
    for (int k = 0; k < GRID_RUNS; ++k) {
        dct_run_options opt = dct_run_options_default();
        opt.stage = stages[k / 9];
        opt.rise_rate_bar_per_s = rates[(k / 3) % 3];
        opt.max_pressure_bar = pressures[k % 3];
        cache.runs[k] = dct_sim_result_create();
        cache.status[k] = dct_sim_run(cache.model, &opt, cache.runs[k]);
    }
}

/// Every run called synchronised keeps 0 <= s <= 50 rpm on every grid and event row of
/// [t_sync, t_sync + 0.2 s] (the definition); the edge gets the root-location tolerance.
static void grid_synchronised_runs_should_stay_in_the_band_for_the_dwell(void)
{
    grid_load();
    int slip_col = dct_trace_column(cache.runs[0]->trace, "even_slip_rpm");
    int time_col = dct_trace_column(cache.runs[0]->trace, "time_s");
    CHECK(slip_col >= 0 && time_col >= 0);
    fprintf(stderr, "stage      rate  p_max  sync  shift_time  reason\n");
    for (int k = 0; k < GRID_RUNS; ++k) {
        const dct_sim_result *r = cache.runs[k];
        CHECK(cache.status[k] == DCT_OK); /* a shift that did not synchronise is a result */
        fprintf(stderr, "%-9s %5.0f %6.1f  %-5s %10.4f  %s\n", stages[k / 9], rates[(k / 3) % 3], pressures[k % 3],
                r->synchronised ? "yes" : "no", r->t_sync_s - r->t_command_s, r->sync_reason);
        if (!r->synchronised) {
            continue;
        }
        const double eps = 1e-3; /* rpm: where the band root was located */
        size_t rows = 0;
        for (size_t i = 0; i < r->trace->row_count; ++i) {
            double t = dct_trace_at(r->trace, i, (size_t)time_col);
            if (t < r->t_sync_s || t > r->t_sync_s + 0.2) {
                continue;
            }
            double s = -dct_trace_at(r->trace, i, (size_t)slip_col);
            ++rows;
            if (!(s >= -eps && s <= 50.0 + eps)) {
                fprintf(stderr, "  run %d: slip %.6g rpm at t = %.6f s\n", k, s, t);
                CHECK(s >= -eps && s <= 50.0 + eps);
                break;
            }
        }
        CHECK(rows >= 1000); /* the whole 0.2 s window is on the trace (0.2 ms grid) */
        for (size_t e = 0; e < r->event_count; ++e) {
            const dct_sim_event *ev = &r->events[e];
            if (ev->clutch == 1 && ev->time_s > r->t_sync_s && ev->time_s <= r->t_sync_s + 0.2) {
                CHECK(ev->mode_after != DCT_CLUTCH_SLIP_FWD && ev->mode_after != DCT_CLUTCH_FREE);
            }
        }
    }
}

/// Every run not synchronised says why and has no metric.
static void grid_unsynchronised_runs_should_have_a_reason_and_no_metric(void)
{
    grid_load();
    for (int k = 0; k < GRID_RUNS; ++k) {
        const dct_sim_result *r = cache.runs[k];
        dct_metrics m;
        CHECK(dct_metrics_compute(cache.model, r, &m) == DCT_OK);
        CHECK(m.synchronised == r->synchronised);
        if (r->synchronised) {
            CHECK(isfinite(m.shift_time_s) && isfinite(m.hub_speed_std_rpm) && isfinite(m.self_excitation_rpm));
            CHECK(isfinite(m.shuffle_rpm) && isfinite(m.mesh_dynamic_factor_max) && isfinite(m.friction_loss_j));
            continue;
        }
        CHECK(strlen(r->sync_reason) > 20);
        CHECK(isnan(m.shift_time_s) && isnan(m.hub_speed_std_rpm) && isnan(m.friction_loss_j));
        CHECK(isnan(m.self_excitation_rpm) && isnan(m.shuffle_rpm) && isnan(m.handover_share_min));
        CHECK(isnan(m.tie_up_nm) && isnan(m.mesh_dynamic_factor_max) && isnan(m.min_hub_speed_rpm));
        CHECK(isnan(m.end_slip_rpm) && isnan(m.stick_slip_soft) && m.slip_reversal == -1);
    }
}

/// The final-stage 10 bar/s, 4 bar case (a 90 Hz stick-slip limit cycle under the old
/// first-crossing rule): truly synchronised per the rule (checked on the trace above) or
/// reported not synchronised; if not, the search sees an infeasible point with the reason.
static void limit_cycle_case_should_be_honest(void)
{
    grid_load();
    int k = 2 * 9 + 0 * 3 + 0;
    const dct_sim_result *r = cache.runs[k];
    if (r->synchronised) {
        CHECK(r->t_sync_confirmed_s - r->t_sync_s >= 0.2 - 1e-9);
        return;
    }
    CHECK_STR_CONTAINS(r->sync_reason, "band");
    dct_calib_objective obj;
    memset(&obj, 0, sizeof obj);
    obj.problem = cache.problem;
    obj.model = cache.model;
    obj.fidelity = DCT_FIDELITY_FULL;
    dct_calib_stage_point("final", &obj.point);
    dct_eval e;
    memset(&e, 0, sizeof e);
    const double x[2] = {10.0, 4.0};
    CHECK(dct_calib_evaluate(&obj, x, &e) == DCT_ERR_NOT_SYNCED);
    CHECK_STR_CONTAINS(e.reason, "not synchronised: ");
    char head[100];
    memcpy(head, r->sync_reason, sizeof head - 1); /* the evaluation's reason is shorter */
    head[sizeof head - 1] = '\0';
    CHECK_STR_CONTAINS(e.reason, head);
}

/// The load and kinematic limits on the 27 default-mode runs: each mesh's peak force
/// within 2x the peak of its 50 ms average, no loaded mesh leaving its drive flank (with the
/// backlash on, a reversal under load is a tooth impact), no hub below 0 rpm, no on-coming slip
/// reversal after the off-going opened, and micro-slip, not stick: no lock of the on-coming in
/// the dwell (the slip loop's target is 25 rpm inside the 0-50 rpm band).
static void grid_loads_and_kinematics_should_hold(void)
{
    grid_load();
    for (int k = 0; k < GRID_RUNS; ++k) {
        const dct_sim_result *r = cache.runs[k];
        dct_metrics m;
        CHECK(r->synchronised && dct_metrics_compute(cache.model, r, &m) == DCT_OK);
        if (!r->synchronised) {
            continue;
        }
        CHECK(m.mesh_dynamic_factor_max <= 2.0);
        for (int g = 0; g < m.mesh_count; ++g) CHECK(m.mesh_separations[g] == 0);
        CHECK(m.min_hub_speed_rpm >= 0.0);
        CHECK(m.slip_reversal == 0);
        for (size_t e = 0; e < r->event_count; ++e) {
            const dct_sim_event *ev = &r->events[e];
            if (ev->clutch == cache.model->on_coming_clutch && ev->time_s >= r->t_sync_s &&
                ev->time_s <= r->t_sync_s + 0.2) {
                CHECK(ev->mode_after != DCT_CLUTCH_LOCKED);
            }
        }
    }
}

/// Shift time falls with the rise rate at every stage and pressure (the only required
/// trend: a faster torque build-up ends the inertia phase sooner).
static void grid_shift_time_should_fall_with_the_rise_rate(void)
{
    grid_load();
    for (int st = 0; st < 3; ++st) {
        for (int p = 0; p < 3; ++p) {
            for (int i = 0; i + 1 < 3; ++i) {
                const dct_sim_result *a = cache.runs[9 * st + 3 * i + p], *b = cache.runs[9 * st + 3 * (i + 1) + p];
                double ta = a->t_sync_s - a->t_command_s, tb = b->t_sync_s - b->t_command_s;
                if (!(tb < ta)) {
                    fprintf(stderr, "  %s %g bar: %g bar/s %.4f s, %g bar/s %.4f s\n", stages[st], pressures[p],
                            rates[i], ta, rates[i + 1], tb);
                }
                CHECK(tb < ta);
            }
        }
    }
}

int main(void)
{
    sync_should_refuse_a_stay_shorter_than_the_dwell();
    sync_should_confirm_a_stay_of_the_dwell_at_its_entry();
    sync_should_count_a_reversal_as_outside();
    sync_should_say_when_the_band_was_never_reached();
    phenomena_should_match_closed_forms_on_a_synthetic_trace();
    grid_synchronised_runs_should_stay_in_the_band_for_the_dwell();
    grid_unsynchronised_runs_should_have_a_reason_and_no_metric();
    limit_cycle_case_should_be_honest();
    grid_loads_and_kinematics_should_hold();
    grid_shift_time_should_fall_with_the_rise_rate();
    for (int k = 0; k < GRID_RUNS; ++k) dct_sim_result_destroy(cache.runs[k]);
    dct_model_destroy(cache.model);
    dct_problem_free(cache.problem);
    return check_report("test_sync_metrics");
}
