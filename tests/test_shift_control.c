// SPDX-License-Identifier: MIT
/// The coordinated shift control asserted on traces (docs/model.md "Coordinated handover",
/// "Micro-slip end state"): the pressure profile and the handover of the default run, the
/// handover share >= 0.9 at the paper's 3x3 levels x 3 stages, a paper-mode run whose
/// open-loop release opens a torque hole the share sees, and p_max as a real knob.
/// Runs are cached across cases (one static table) to keep the test short.
#include <math.h>
#include <string.h>

#include "check.h"
#include "dctcal/control.h"
#include "dctcal/effects.h"
#include "dctcal/metrics.h"
#include "sim_fixture.h"

#define MAX_RUNS 40

typedef struct run {
    const char *stage;
    double rate, pmax;
    dct_shift_control control;
    bool short_run;
    dct_problem *problem;
    dct_model *model;
    dct_sim_result *result;
} run;

static run cache[MAX_RUNS];
static int cache_count = 0;

/// The sedan run at (stage, rise rate, max pressure) in a control mode; a short run ends
/// 0.6 s after the command (the handover is over well before: fill 0.08 s + torque phase
/// T_in / (r dT/dp) <= 0.35 s at 10 bar/s).
static const run *get_run(const char *stage, double rate, double pmax, dct_shift_control control, bool short_run)
{
    for (int i = 0; i < cache_count; ++i) {
        run *c = &cache[i];
        if (strcmp(c->stage, stage) == 0 && c->rate == rate && c->pmax == pmax && c->control == control &&
            c->short_run == short_run) {
            return c;
        }
    }
    if (cache_count == MAX_RUNS) {
        fprintf(stderr, "run cache full\n");
        exit(2);
    }
    run *c = &cache[cache_count++];
    *c = (run){stage, rate, pmax, control, short_run, NULL, NULL, NULL};
    dct_problem_error err;
    if (dct_problem_load("problems/sedan_dct6.yaml", &c->problem, &err) != DCT_OK) {
        fprintf(stderr, "%s\n", err.message);
        exit(2);
    }
    c->problem->shift->control = control;
    if (short_run) {
        c->problem->shift->max_shift_time_s = 0.6;
    }
    char msg[256];
    c->model = dct_model_create(c->problem, msg, sizeof msg);
    if (!c->model) {
        fprintf(stderr, "%s\n", msg);
        exit(2);
    }
    c->result = dct_sim_result_create();
    dct_run_options opt = dct_run_options_default();
    opt.stage = stage;
    opt.rise_rate_bar_per_s = rate;
    opt.max_pressure_bar = pmax;
    if (dct_sim_run(c->model, &opt, c->result) != DCT_OK) {
        fprintf(stderr, "run %s %g %g failed: %s\n", stage, rate, pmax, c->result->message);
    }
    return c;
}

static size_t col(const run *r, const char *name)
{
    int c = dct_trace_column(r->result->trace, name);
    if (c < 0) {
        fprintf(stderr, "no column %s\n", name);
        exit(2);
    }
    return (size_t)c;
}

static double at(const run *r, size_t row, size_t c)
{
    return dct_trace_at(r->result->trace, row, c);
}

/// Grid rows only (event rows repeat an instant): their indices, and a 10 ms centred
/// average of column c (removes the >= 68 Hz hub/transfer ripple, which is no torque hole).
typedef struct grid {
    size_t n;
    size_t *row;
} grid;

static grid grid_rows(const run *r)
{
    const dct_trace *tr = r->result->trace;
    grid g = {0, malloc(tr->row_count * sizeof(size_t))};
    double dt = r->model->solver.output_interval_s;
    for (size_t i = 0; i < tr->row_count; ++i) {
        double k = dct_trace_at(tr, i, 0) / dt;
        bool first = g.n == 0 || dct_trace_at(tr, g.row[g.n - 1], 0) < dct_trace_at(tr, i, 0);
        if (fabs(k - round(k)) < 1e-6 && first) {
            g.row[g.n++] = i;
        }
    }
    return g;
}

static void averaged(const run *r, const grid *g, size_t c, double *out)
{
    size_t half = (size_t)lround(0.005 / r->model->solver.output_interval_s);
    double *prefix = malloc((g->n + 1) * sizeof *prefix);
    prefix[0] = 0.0;
    for (size_t i = 0; i < g->n; ++i) {
        prefix[i + 1] = prefix[i] + at(r, g->row[i], c);
    }
    for (size_t i = 0; i < g->n; ++i) {
        size_t a = i >= half ? i - half : 0, b = i + half + 1 < g->n ? i + half + 1 : g->n;
        out[i] = (prefix[b] - prefix[a]) / (double)(b - a);
    }
    free(prefix);
}

/// Handover share (design 8.2): min over the off-going's fall from 95 % to 5 % of its
/// pre-shift torque of sigma (T_off + T_on) / T_e, relative to the share before the command.
static double handover_share(const run *r)
{
    grid g = grid_rows(r);
    double *off = malloc(g.n * sizeof *off), *on = malloc(g.n * sizeof *on), *te = malloc(g.n * sizeof *te);
    averaged(r, &g, col(r, "odd_torque_nm"), off);
    averaged(r, &g, col(r, "even_torque_nm"), on);
    averaged(r, &g, col(r, "engine_torque_nm"), te);
    double t_cmd = r->result->t_command_s;
    double sum_off = 0.0, sum_share = 0.0;
    long n_pre = 0;
    for (size_t i = 0; i < g.n; ++i) {
        double t = at(r, g.row[i], 0);
        if (t >= t_cmd - 0.05 && t < t_cmd) {
            sum_off += off[i];
            sum_share += off[i] / te[i];
            ++n_pre;
        }
    }
    double sigma = sum_off >= 0.0 ? 1.0 : -1.0;
    double off_pre = sigma * sum_off / (double)n_pre, share_pre = sigma * sum_share / (double)n_pre;
    double worst = INFINITY;
    bool inside = false;
    for (size_t i = 0; i < g.n; ++i) {
        if (at(r, g.row[i], 0) < t_cmd) continue;
        double s_off = sigma * off[i];
        if (!inside && s_off <= 0.95 * off_pre) inside = true;
        if (!inside) continue;
        worst = fmin(worst, sigma * (off[i] + on[i]) / te[i] / share_pre);
        if (s_off <= 0.05 * off_pre) break;
    }
    free(off);
    free(on);
    free(te);
    free(g.row);
    return worst;
}

static const char *const stages[] = {"early", "metaphase", "final"};
static const double rates[] = {10.0, 20.0, 35.0};
static const double pmaxes[] = {4.0, 5.5, 7.0};

/// Design 8.2: with the off-going locked, T_off + T_on = T_in by the constraint and the
/// off-going capacity follows (1 + m)(T_in - T_on) + M_tie, so the pair carries the input
/// torque until the handover; 0.1 is left for ripple and the estimate's filter lag.
static void handover_share_should_stay_above_0_9(void)
{
    double worst = INFINITY;
    for (int s = 0; s < 3; ++s) {
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                const run *r = get_run(stages[s], rates[i], pmaxes[j], DCT_SHIFT_CONTROL_COORDINATED, true);
                double share = handover_share(r);
                worst = fmin(worst, share);
                if (!(share >= 0.9)) {
                    fprintf(stderr, "share %s %g bar/s %g bar: %.3f\n", stages[s], rates[i], pmaxes[j], share);
                }
                CHECK(share >= 0.9);
            }
        }
    }
    printf("coordinated: worst handover share %.3f over 27 runs\n", worst);
}

/// The paper's open-loop release at 10 bar/s, final stage: the off-going falls at 20 bar/s
/// while the on-coming rises at 10, so their sum dips (the issue measured 0.26).
static void paper_release_should_open_a_torque_hole(void)
{
    const run *r = get_run("final", 10.0, 5.5, DCT_SHIFT_CONTROL_PAPER, true);
    double share = handover_share(r);
    printf("paper: handover share %.3f (final, 10 bar/s)\n", share);
    CHECK(share < 0.9);
}

/// M_tie and the off-going pressure of M_tie, from the trace (T_in estimate at the command)
/// and the nominal parameters, as the controller computes them (docs/model.md).
static void tie_margin(const run *r, double *m_tie, double *p_tie)
{
    const dct_model *m = r->model;
    const dct_model_clutch *off = &m->clutches[m->off_going_clutch];
    size_t c_in = col(r, "ctl_input_torque_est_nm");
    double t_in = NAN;
    for (size_t i = 0; i < r->result->trace->row_count; ++i) {
        if (at(r, i, 0) >= r->result->t_command_s) {
            t_in = at(r, i, c_in);
            break;
        }
    }
    const dct_friction_def *fd = &m->frictions[off->friction];
    dct_friction_params fp;
    dct_friction_for_stage(fd, r->stage, &fp);
    double b = fp.peak * dct_friction_mu(&fp, 0.0, NULL) * off->arm_m;
    *m_tie = m->shift.tie_up_margin * fabs(t_in);
    *p_tie = off->kiss_point_bar + *m_tie / (b * 1e5 * off->piston_area_m2);
}

/// Design 8.6 (a): the on-coming command is the calibrated ramp p_kiss + r (t - t_fill) until
/// the ramp ends or the micro-slip engages, and never above p_max.
static void oncoming_ramp_should_follow_the_calibration(const run *r)
{
    const dct_model *m = r->model;
    double kiss = m->clutches[m->on_coming_clutch].kiss_point_bar;
    double t_fill = r->result->t_fill_end_s;
    double t_end = fmin(t_fill + (r->pmax - kiss) / r->rate, r->result->t_engage_s);
    size_t c_p = col(r, "even_pressure_cmd_bar");
    double worst = 0.0, highest = 0.0;
    for (size_t i = 0; i < r->result->trace->row_count; ++i) {
        double t = at(r, i, 0), p = at(r, i, c_p);
        highest = fmax(highest, p);
        if (t >= t_fill && t < t_end) {
            worst = fmax(worst, fabs(p - (kiss + r->rate * (t - t_fill))));
        }
    }
    CHECK(worst <= 1e-9);
    CHECK(highest <= r->pmax + 1e-12);
}

/// Design 8.6 (b, c): while the off-going is locked in the torque phase its capacity exceeds
/// its load by (1 + m)(T_in^ - T_on^) - (T_in - T_on) + M_tie >= M_tie - (1 + m) |T_in error|
/// (section 2.2): at least half of M_tie when the error is within M_tie / (2 (1 + m)), as the
/// design assumed, else the bound with the measured error (`input_error_nm`, test (d)); after
/// the handover its pressure falls from p(M_tie) at the release rate and reaches the kiss
/// point by t_h + (p(M_tie) - p_kiss) / r_rel (+ 1 ms for the output grid).
static void offgoing_should_stay_locked_then_release(const run *r, double input_error_nm)
{
    const dct_model *m = r->model;
    double m_tie, p_tie;
    tie_margin(r, &m_tie, &p_tie);
    size_t c_cap = col(r, "odd_capacity_nm"), c_tq = col(r, "odd_torque_nm"), c_st = col(r, "odd_state");
    size_t c_ph = col(r, "shift_phase"), c_p = col(r, "odd_pressure_bar");
    double t_h = r->result->t_handover_s;
    CHECK(isfinite(t_h));
    double kiss = m->clutches[m->off_going_clutch].kiss_point_bar;
    double t_open = t_h + (p_tie - kiss) / m->shift.off_going_release_rate_bar_per_s + 1e-3;
    double margin_min = INFINITY, p_late = 0.0;
    for (size_t i = 0; i < r->result->trace->row_count; ++i) {
        double t = at(r, i, 0);
        if (at(r, i, c_ph) == DCT_PHASE_TORQUE && at(r, i, c_st) == DCT_CLUTCH_LOCKED) {
            margin_min = fmin(margin_min, at(r, i, c_cap) - fabs(at(r, i, c_tq)));
        }
        if (t >= t_open) {
            p_late = fmax(p_late, at(r, i, c_p));
        }
    }
    printf("off-going: M_tie %.2f N m, least capacity margin while locked %.2f N m, t_h %.4f s\n", m_tie, margin_min,
           t_h);
    double need = fmin(0.5 * m_tie, m_tie - m->shift.off_going_step_margin * input_error_nm);
    CHECK(margin_min >= need - 1e-9);
    CHECK(p_late <= kiss);
}

/// Design 8.6 (d), section 2.2: tie-up (off-going torque against its pre-shift sign before
/// it opens) is bounded by M_tie + (1 + m) |T_in estimate error|; the error is measured on
/// the trace against T_e - J_in a_drum (10 ms averages: ripple above 68 Hz is no tie-up).
static double tie_up_should_stay_within_its_bound(const run *r)
{
    const dct_model *m = r->model;
    double m_tie, p_tie;
    tie_margin(r, &m_tie, &p_tie);
    grid g = grid_rows(r);
    double *off = malloc(g.n * sizeof *off), *drum = malloc(g.n * sizeof *drum), *est = malloc(g.n * sizeof *est),
           *te = malloc(g.n * sizeof *te);
    averaged(r, &g, col(r, "odd_torque_nm"), off);
    averaged(r, &g, col(r, "drum_speed_rpm"), drum);
    averaged(r, &g, col(r, "ctl_input_torque_est_nm"), est);
    averaged(r, &g, col(r, "engine_torque_nm"), te);
    double j_in = m->bodies[m->engine_body].inertia_kgm2 + m->bodies[m->clutches[m->off_going_clutch].a].inertia_kgm2;
    double dt = m->solver.output_interval_s, t_cmd = r->result->t_command_s, t_open = r->result->t_inertia_start_s;
    double sigma = -1.0; // the drum drives the hub: the off-going torque on the drum is negative
    double tie = 0.0, err = 0.0;
    for (size_t i = 1; i + 1 < g.n; ++i) {
        double t = at(r, g.row[i], 0);
        if (t < t_cmd || t > t_open) continue;
        tie = fmax(tie, -sigma * off[i]);
        double a_drum = (drum[i + 1] - drum[i - 1]) / (2.0 * dt) * M_PI / 30.0;
        err = fmax(err, fabs(est[i] - (te[i] - j_in * a_drum)));
    }
    double bound = m_tie + m->shift.off_going_step_margin * err;
    printf("tie-up %.2f N m, bound %.2f N m (estimate error %.2f N m)\n", tie, bound, err);
    CHECK(tie <= bound);
    free(off);
    free(drum);
    free(est);
    free(te);
    free(g.row);
    return err;
}

/// Design 8.6 (e, f): the phases run BEFORE, FILL, TORQUE, INERTIA, MICROSLIP (then AFTER
/// if the clutch locks), the inertia phase starting at the off-going's kiss point after the
/// handover; from the synchronisation to the end of the run (0.5 s) the slip stays inside the
/// band (0, band_rpm] and
/// within half the band of its reference (the conditional integration keeps the shuffle the
/// engagement excites from winding the loop up into lock-up, docs/model.md 5.2).
static void phases_and_microslip_should_follow_the_law(const run *r)
{
    const dct_model *m = r->model;
    size_t c_ph = col(r, "shift_phase"), c_s = col(r, "even_slip_rpm"), c_ref = col(r, "ctl_slip_ref_rpm");
    int seq[8], n = 0;
    for (size_t i = 0; i < r->result->trace->row_count && n < 8; ++i) {
        int p = (int)at(r, i, c_ph);
        if (n == 0 || seq[n - 1] != p) seq[n++] = p;
    }
    const int want[] = {DCT_PHASE_BEFORE,  DCT_PHASE_FILL,      DCT_PHASE_TORQUE,
                        DCT_PHASE_INERTIA, DCT_PHASE_MICROSLIP, DCT_PHASE_AFTER};
    // AFTER marks the on-coming's first lock (the TCU's end of the inertia phase); a clutch the
    // slip loop holds in micro-slip through the run never gets there.
    int n_want = isfinite(r->result->t_first_lock_s) ? 6 : 5;
    CHECK(n == n_want);
    for (int k = 0; k < n && k < n_want; ++k) CHECK(seq[k] == want[k]);
    double m_tie, p_tie;
    tie_margin(r, &m_tie, &p_tie);
    double kiss = m->clutches[m->off_going_clutch].kiss_point_bar;
    CHECK_NEAR(r->result->t_inertia_start_s,
               r->result->t_handover_s + (p_tie - kiss) / m->shift.off_going_release_rate_bar_per_s, 1e-9);
    double worst = 0.0, s_lo = INFINITY, s_hi = -INFINITY;
    grid g = grid_rows(r);
    for (size_t i = 0; i < g.n; ++i) {
        double t = at(r, g.row[i], 0), slip = -at(r, g.row[i], c_s);
        if (t >= r->result->t_sync_s) {
            worst = fmax(worst, fabs(slip - at(r, g.row[i], c_ref)));
            s_lo = fmin(s_lo, slip);
            s_hi = fmax(s_hi, slip);
        }
    }
    free(g.row);
    printf("micro-slip: engaged at %.4f s, from t_sync %.4f s to the end slip in [%.2f, %.2f] rpm, worst |s - s_ref| "
           "%.1f rpm\n",
           r->result->t_engage_s, r->result->t_sync_s, s_lo, s_hi, worst);
    CHECK(s_lo >= -1e-6 && s_hi <= m->shift.slip_control.band_rpm);
    // Micro-slip, not stick and break-away: the slip stays off zero and within half the band of
    // its reference (the design's tracking requirement).
    CHECK(s_lo > 0.0);
    CHECK(worst <= 0.5 * m->shift.slip_control.band_rpm);
}

/// p_max stays a knob in micro-slip where the ramp reaches it: it sets the inertia-phase torque
/// (so the approach rate, the engagement slip and the heat). Final stage, 20 bar/s: the ramp
/// reaches 4 bar before the slip loop takes over, so 4 and 5.5 bar differ. And causality: where
/// the ramp has not reached 5.5 bar when the loop takes over (the loop then only lowers the
/// pressure), 5.5 and 7 bar are the same shift.
static void max_pressure_should_stay_a_knob(void)
{
    double loss[3], reached[3];
    for (int j = 0; j < 3; ++j) {
        const run *r = get_run("final", 20.0, pmaxes[j], DCT_SHIFT_CONTROL_COORDINATED, false);
        const dct_model *m = r->model;
        loss[j] = r->result->friction_loss_j[m->on_coming_clutch] + r->result->friction_loss_j[m->off_going_clutch];
        size_t c_p = col(r, "even_pressure_bar"), c_ph = col(r, "shift_phase");
        reached[j] = 0.0;
        for (size_t i = 0; i < r->result->trace->row_count && (int)at(r, i, c_ph) != DCT_PHASE_MICROSLIP; ++i) {
            reached[j] = fmax(reached[j], at(r, i, c_p));
        }
        printf("p_max %.1f bar: friction loss %.1f J, ramp at the engagement %.2f bar\n", pmaxes[j], loss[j],
               reached[j]);
    }
    // Equal would mean within the solver's relative tolerance (1e-5): ask for 100x that.
    CHECK(reached[0] >= pmaxes[0] - 1e-9);
    CHECK(fabs(loss[0] - loss[1]) > 1e-3 * loss[1]);
    if (reached[2] < pmaxes[1]) {
        CHECK(fabs(loss[1] - loss[2]) <= 1e-4 * loss[1]);
    }
}

/// Design 8.7: the TCU's estimates are wrong when the actuator is (kiss point off by 0.3 bar,
/// a 25 ms lag with 10 ms dead time, a 10 % overshoot), but the feedback must still finish
/// the shift. Final stage, 20 bar/s, 5.5 bar: synchronised, the handover share >= 0.8, and the
/// tie-up within the bound of the design's 2.2 with the kiss error as the estimate error:
/// M_tie + (1 + m) x 0.3 bar x the off-going capacity per bar.
static void coordinated_control_should_survive_actuator_errors(void)
{
    const char *specs[] = {"kiss_offset:bar=0.3", "kiss_offset:bar=-0.3", "hydraulic_lag:tau_s=0.025,dead_time_s=0.01",
                           "pressure_overshoot:fraction=0.1"};
    const run *nominal = get_run("final", 20.0, 5.5, DCT_SHIFT_CONTROL_COORDINATED, false);
    const dct_model *m = nominal->model;
    const dct_model_clutch *off = &m->clutches[m->off_going_clutch];
    CHECK(off->friction == m->clutches[m->on_coming_clutch].friction); // one lining: result->mu_s is the off-going's
    double m_tie, p_tie;
    tie_margin(nominal, &m_tie, &p_tie);
    double per_bar = nominal->result->mu_s * 1e5 * off->piston_area_m2 * off->arm_m;
    double bound = m_tie + m->shift.off_going_step_margin * 0.3 * per_bar;
    for (size_t k = 0; k < sizeof specs / sizeof specs[0]; ++k) {
        dct_run_options opt = dct_run_options_default();
        opt.stage = "final";
        opt.rise_rate_bar_per_s = 20.0;
        opt.max_pressure_bar = 5.5;
        char err[256];
        CHECK(dct_effects_apply_spec(specs[k], &opt.effects, NULL, err, sizeof err) == DCT_OK);
        dct_sim_result *r = dct_sim_result_create();
        dct_metrics met;
        CHECK(dct_sim_run(m, &opt, r) == DCT_OK && dct_metrics_compute(m, r, &met) == DCT_OK);
        printf("%s: synchronised %d, handover share %.3f, tie-up %.2f N m (bound %.2f)\n", specs[k], r->synchronised,
               met.handover_share_min, met.tie_up_nm, bound);
        CHECK(r->synchronised);
        CHECK(met.handover_share_min >= 0.8);
        CHECK(!(met.tie_up_nm > bound)); // NaN (no tie-up at all) passes
        dct_sim_result_destroy(r);
    }
}

int main(void)
{
    const run *def = get_run("early", 20.0, 5.5, DCT_SHIFT_CONTROL_COORDINATED, false);
    oncoming_ramp_should_follow_the_calibration(def);
    double input_error_nm = tie_up_should_stay_within_its_bound(def);
    offgoing_should_stay_locked_then_release(def, input_error_nm);
    phases_and_microslip_should_follow_the_law(def);
    max_pressure_should_stay_a_knob();
    handover_share_should_stay_above_0_9();
    paper_release_should_open_a_torque_hole();
    coordinated_control_should_survive_actuator_errors();
    for (int i = 0; i < cache_count; ++i) {
        dct_sim_result_destroy(cache[i].result);
        dct_model_destroy(cache[i].model);
        dct_problem_free(cache[i].problem);
    }
    printf("%d checks, %d failed\n", check_count, check_failures);
    return check_failures ? 1 : 0;
}
