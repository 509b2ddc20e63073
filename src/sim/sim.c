// SPDX-License-Identifier: MIT
/// The simulation driver: integration between events (sim/integrator.h: CVODES or
/// ARKODE), root finding for every clutch mode switch (eq. 14) and the shift command,
/// re-initialisation at each event and pressure-profile breakpoint, and the trace on a
/// fixed output grid.
#include "dctcal/sim.h"

#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/clock.h"
#include "base/grow.h"
#include "dctcal/signal.h"
#include "sim/integrator.h"
#include "sim/sim_impl.h"

enum {
    ROOTS_PER_CLUTCH = 3,
    SYNC_ROOTS = 2
};

/// First root slot of the synchronisation block (after the clutches and the shift command).
/// Root slots: ROOTS_PER_CLUTCH per clutch, the shift command, the coordinated controller's
/// DCT_CONTROL_ROOTS (coordinated mode only), then the SYNC_ROOTS of the sync band.
static int sync_root_base(const dct_sim *s)
{
    return ROOTS_PER_CLUTCH * s->model->clutch_count + 1 + (s->control_index >= 0 ? DCT_CONTROL_ROOTS : 0);
}

dct_run_options dct_run_options_default(void)
{
    dct_run_options o;
    memset(&o, 0, sizeof o);
    o.stage = NULL;
    o.life_km = NAN;
    o.rise_rate_bar_per_s = NAN;
    o.max_pressure_bar = NAN;
    o.fidelity = DCT_FIDELITY_FULL;
    o.friction_mode = DCT_FRICTION_EVENTS;
    o.regularisation_radps = 0.5;
    o.wall_time_limit_s = 0.0;
    o.record_trace = true;
    o.quad_error_control = false;
    o.friction_law = DCT_FRICTION_LAW_COUNT;
    o.damping_scale = NAN;
    return o;
}

static double slip_of(const dct_sim *s, const double *y, int c)
{
    const dct_model_clutch *cl = &s->model->clutches[c];
    return y[2 * cl->b + 1] - y[2 * cl->a + 1];
}

int dct_resolve_modes(dct_sim *s, double t, const double *y, unsigned forced)
{
    const dct_model *m = s->model;
    if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
        return 0;
    }
    for (int iter = 0; iter < 4 * DCT_MAX_CLUTCHES; ++iter) {
        if (dct_sim_eval(s, t, y, NULL) < 0) {
            return -1;
        }
        bool changed = false;
        for (int c = 0; c < m->clutch_count; ++c) {
            if (s->plant.mode[c] != DCT_CLUTCH_LOCKED) {
                continue;
            }
            if (s->out.clutch_engage[c] <= 0.0) {
                s->plant.mode[c] = DCT_CLUTCH_FREE;
                changed = true;
            } else if (s->out.clutch_torque[c] > s->out.clutch_hold_nm[c]) {
                s->plant.mode[c] = DCT_CLUTCH_SLIP_FWD;
                changed = true;
            } else if (s->out.clutch_torque[c] < -s->out.clutch_hold_nm[c]) {
                s->plant.mode[c] = DCT_CLUTCH_SLIP_BWD;
                changed = true;
            }
            if (changed) {
                break; // re-solve: one break-away changes the other locked torques
            }
        }
        (void)forced;
        if (!changed) {
            return 0;
        }
    }
    return 0;
}

/* ---- integrator callbacks ---- */

static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *user)
{
    dct_sim *s = user;
    ++s->rhs_calls;
    int rc = dct_sim_eval_cached(s, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return rc == 0 ? 0 : (rc > 0 ? 1 : -1);
}

/// The quadratures' integrands from the last evaluation: the energy ledger's powers.
static void ledger_powers(const dct_sim *s, double *q)
{
    q[DCT_Q_SOURCE] = s->out.power_source_w;
    q[DCT_Q_DAMPING] = s->out.power_damping_w;
    q[DCT_Q_ROAD] = s->out.power_road_w;
    q[DCT_Q_CONSTRAINT] = s->out.power_constraint_w;
    for (int c = 0; c < s->model->clutch_count; ++c) {
        q[DCT_Q_FRICTION0 + c] = s->out.power_friction_w[c];
    }
}

static int quad_rhs(sunrealtype t, N_Vector y, N_Vector qdot, void *user)
{
    dct_sim *s = user;
    if (dct_sim_eval_cached(s, t, N_VGetArrayPointer(y), NULL) < 0) {
        return -1;
    }
    ledger_powers(s, N_VGetArrayPointer(qdot));
    return 0;
}

/// ERKStep: the state's derivative, then the ledger's powers in the n_quad entries after it.
static int rhs_with_quad(sunrealtype t, N_Vector y, N_Vector ydot, void *user)
{
    dct_sim *s = user;
    ++s->rhs_calls;
    double *f = N_VGetArrayPointer(ydot);
    int rc = dct_sim_eval_cached(s, t, N_VGetArrayPointer(y), f);
    if (rc != 0) {
        return rc > 0 ? 1 : -1;
    }
    ledger_powers(s, f + s->plant.n_state);
    return 0;
}

/// Root functions: per clutch three slots whose meaning depends on the mode, then the shift command.
static int roots(sunrealtype t, N_Vector yv, sunrealtype *g, void *user)
{
    dct_sim *s = user;
    ++s->root_calls;
    const double *y = N_VGetArrayPointer(yv);
    if (dct_sim_eval_cached(s, t, y, NULL) < 0) {
        return -1;
    }
    const dct_model *m = s->model;
    for (int c = 0; c < m->clutch_count; ++c) {
        double *gc = g + ROOTS_PER_CLUTCH * c;
        double w_rel = slip_of(s, y, c);
        double tol = m->clutches[c].lock_tolerance_radps;
        gc[0] = gc[1] = gc[2] = 1.0;
        if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
            // No modes: only the on-coming clutch's entry into the slip band (synchronisation).
            if (c == m->on_coming_clutch && s->ctl.phase != DCT_PHASE_BEFORE && s->ctl.phase != DCT_PHASE_AFTER) {
                gc[2] = fabs(w_rel) - tol;
            }
            continue;
        }
        switch (s->plant.mode[c]) {
        case DCT_CLUTCH_FREE:
            gc[0] = s->out.clutch_engage[c];
            break;
        case DCT_CLUTCH_SLIP_FWD:
        case DCT_CLUTCH_SLIP_BWD:
            gc[0] = w_rel;                                  // stick
            gc[1] = s->out.clutch_engage[c];                // release
            gc[2] = w_rel - (double)s->plant.mode[c] * tol; // slip band (sync, hysteresis)
            break;
        case DCT_CLUTCH_LOCKED:
            gc[0] = s->out.clutch_torque[c] - s->out.clutch_hold_nm[c]; // break forward
            gc[1] = s->out.clutch_torque[c] + s->out.clutch_hold_nm[c]; // break backward
            gc[2] = s->out.clutch_engage[c];                            // release
            break;
        default:
            break;
        }
    }
    double *gs = g + ROOTS_PER_CLUTCH * m->clutch_count;
    gs[0] = 1.0;
    if (s->ctl.active && s->ctl.phase == DCT_PHASE_BEFORE && !s->opt.replay) {
        double v = y[2 * m->vehicle_body + 1] * s->model->vehicle.wheel_radius_m;
        gs[0] = v - s->ctl.upshift_speed_mps;
    }
    if (s->control_index >= 0) { // CONTROL_ROOTS: the coordinated controller's block, after the command
        dct_control_roots(&s->ctl, &s->est, gs + 1);
    }
    dct_sync_roots(s, y, g + sync_root_base(s));
    return 0;
}

static void root_directions(const dct_sim *s, int *dir)
{
    const dct_model *m = s->model;
    for (int c = 0; c < m->clutch_count; ++c) {
        int *d = dir + ROOTS_PER_CLUTCH * c;
        d[0] = d[1] = d[2] = 0;
        if (s->opt.friction_mode == DCT_FRICTION_REGULARISED) {
            d[2] = -1;
            continue;
        }
        switch (s->plant.mode[c]) {
        case DCT_CLUTCH_FREE:
            d[0] = 1;
            break;
        case DCT_CLUTCH_SLIP_FWD:
            d[0] = -1;
            d[1] = -1;
            break;
        case DCT_CLUTCH_SLIP_BWD:
            d[0] = 1;
            d[1] = -1;
            break;
        case DCT_CLUTCH_LOCKED:
            d[0] = 1;
            d[1] = -1;
            d[2] = -1;
            break;
        default:
            break;
        }
    }
    dir[ROOTS_PER_CLUTCH * m->clutch_count] = 1;
    if (s->control_index >= 0) {
        dct_control_root_directions(dir + ROOTS_PER_CLUTCH * m->clutch_count + 1);
    }
    dir[sync_root_base(s)] = dir[sync_root_base(s) + 1] = 0; // band entries and exits (SYNC_ROOTS)
}

/// Each integrated value's tolerance, rel x |y| + abs: angles and bearing displacements get
/// absolute tolerances only, since the elastic deflections are tiny differences of large
/// absolute angles; entries after the state are the energy ledger (ERKStep), with the
/// tolerances CVODES gives its quadratures. At full fidelity every tolerance is times
/// solver.full_tolerance_factor. Fixed for the run, so the weights below are one pass.
static void set_tolerances(dct_sim *s, int n_total)
{
    const dct_solver_def *sv = &s->model->solver;
    const double factor = s->plant.full ? sv->full_tolerance_factor : 1.0;
    double *rel = s->tol_rel, *abs_tol = s->tol_abs;
    for (int i = 0; i < n_total; ++i) {
        rel[i] = sv->rtol;
        abs_tol[i] = i < s->plant.n_state ? sv->atol_speed_radps : DCT_LEDGER_ATOL_J;
    }
    for (int i = 0; i < s->model->body_count; ++i) {
        rel[2 * i] = 0.0;
        abs_tol[2 * i] = sv->atol_angle_rad;
        int k = s->plant.bearing_index[i];
        if (s->plant.full && k >= 0) {
            rel[k] = rel[k + 1] = 0.0;
            abs_tol[k] = abs_tol[k + 1] = sv->atol_displacement_m;
            abs_tol[k + 2] = abs_tol[k + 3] = sv->atol_displacement_m * 1e3;
        }
    }
    if (s->plant.engine_torque_index >= 0) {
        abs_tol[s->plant.engine_torque_index] = 1e-4;
    }
    if (factor != 1.0) {
        for (int i = 0; i < n_total; ++i) {
            rel[i] *= factor;
            abs_tol[i] *= factor;
        }
    }
}

/// Error weights 1 / (rel |y| + abs) from set_tolerances.
static int error_weights(N_Vector yv, N_Vector wv, void *user)
{
    const dct_sim *s = user;
    const double *y = N_VGetArrayPointer(yv), *rel = s->tol_rel, *abs_tol = s->tol_abs;
    double *w = N_VGetArrayPointer(wv);
    const sunindextype n = N_VGetLength(yv);
    for (sunindextype i = 0; i < n; ++i) {
        w[i] = 1.0 / (rel[i] * fabs(y[i]) + abs_tol[i]);
    }
    return 0;
}

/// Keeps the integrator's last error text for the failure message instead of printing it.
static void integrator_error_handler(int error_code, const char *module, const char *function, char *msg, void *user)
{
    dct_sim *s = user;
    (void)module;
    if (error_code < 0) {
        snprintf(s->solver_message, sizeof s->solver_message, "%s: %s", function, msg);
    }
}

/* ---- results bookkeeping ---- */

static int push_event(dct_sim_result *r, double t, int clutch, int before, int after, double slip, double torque)
{
    dct_sim_event *events = dct_grow(r->events, &r->event_capacity, r->event_count + 1, sizeof *events, 64);
    if (!events) {
        return -1;
    }
    r->events = events;
    r->events[r->event_count++] = (dct_sim_event){t, clutch, before, after, slip, torque};
    return 0;
}

static int push_episode(dct_sim_result *r, double t)
{
    dct_slip_episode *episodes =
        dct_grow(r->episodes, &r->episode_capacity, r->episode_count + 1, sizeof *episodes, 16);
    if (!episodes) {
        return -1;
    }
    r->episodes = episodes;
    r->episodes[r->episode_count++] = (dct_slip_episode){t, NAN, 0.0};
    return 0;
}

/// Column layout of the trace.
static dct_trace *make_trace(const dct_sim *s, size_t rows)
{
    const dct_model *m = s->model;
    size_t n = 1 + (size_t)m->body_count + 5 * (size_t)m->clutch_count + (size_t)m->mesh_count + 4 +
               dct_sim_extra_column_count(m);
    char **names = calloc(n, sizeof *names);
    if (!names) {
        return NULL;
    }
    size_t k = 0;
    char buf[160];
#define ADD_NAME(...)                                                                                                  \
    do {                                                                                                               \
        snprintf(buf, sizeof buf, __VA_ARGS__);                                                                        \
        names[k] = malloc(strlen(buf) + 1);                                                                            \
        if (names[k]) strcpy(names[k], buf);                                                                           \
        ++k;                                                                                                           \
    } while (0)
    ADD_NAME("time_s");
    for (int i = 0; i < m->body_count; ++i) ADD_NAME("%s_speed_rpm", m->bodies[i].name);
    for (int c = 0; c < m->clutch_count; ++c) {
        ADD_NAME("%s_slip_rpm", m->clutches[c].name);
        ADD_NAME("%s_torque_nm", m->clutches[c].name);
        ADD_NAME("%s_pressure_cmd_bar", m->clutches[c].name);
        ADD_NAME("%s_pressure_bar", m->clutches[c].name);
        ADD_NAME("%s_state", m->clutches[c].name);
    }
    for (int g = 0; g < m->mesh_count; ++g) ADD_NAME("%s_mesh_force_n", m->meshes[g].name);
    ADD_NAME("engine_torque_nm");
    ADD_NAME("engine_intervention_nm");
    ADD_NAME("vehicle_speed_kmh");
    ADD_NAME("shift_phase");
    for (size_t i = 0; k < n; ++i) {
        char extra[96];
        dct_sim_extra_column_name(m, i, extra, sizeof extra);
        ADD_NAME("%s", extra);
    }
#undef ADD_NAME
    dct_trace *tr = NULL;
    bool ok = true;
    for (size_t i = 0; i < n; ++i) ok = ok && names[i];
    if (ok) {
        tr = dct_trace_create(n, (const char *const *)names, rows);
    }
    for (size_t i = 0; i < n; ++i) free(names[i]);
    free(names);
    return tr;
}

static int record_row(dct_sim *s, dct_sim_result *r, double t, const double *y)
{
    if (!r->trace) {
        return 0;
    }
    const dct_model *m = s->model;
    dct_sim_eval(s, t, y, NULL);
    double row[512];
    size_t k = 0;
    const double to_rpm = 30.0 / DCT_PI;
    row[k++] = t;
    for (int i = 0; i < m->body_count; ++i) row[k++] = y[2 * i + 1] * to_rpm;
    for (int c = 0; c < m->clutch_count; ++c) {
        row[k++] = slip_of(s, y, c) * to_rpm;
        row[k++] = s->out.clutch_torque[c];
        row[k++] = s->out.pressure_cmd_bar[c];
        row[k++] = s->out.pressure_bar[c];
        row[k++] = (double)s->plant.mode[c];
    }
    for (int g = 0; g < m->mesh_count; ++g) row[k++] = s->out.mesh_force_n[g];
    row[k++] = m->engine_body >= 0 ? s->out.engine_torque_nm : 0.0;
    row[k++] = m->engine_body >= 0 ? s->out.engine_intervention_nm : 0.0;
    row[k++] = m->vehicle_body >= 0 ? y[2 * m->vehicle_body + 1] * s->model->vehicle.wheel_radius_m * 3.6 : 0.0;
    row[k++] = (double)s->ctl.phase;
    k += dct_sim_extra_row(s, row + k);
    return dct_trace_append(r->trace, row) == DCT_OK ? 0 : -1;
}

/// Time any pressed, slipping clutch spends at the friction floor, on the output grid.
static void track_mu_floor(dct_sim *s, dct_sim_result *r, double t, const double *y)
{
    // With a trace, record_row has just evaluated (t, y).
    if (!r->trace && dct_sim_eval(s, t, y, NULL) < 0) {
        return;
    }
    for (int c = 0; c < s->model->clutch_count; ++c) {
        if (s->out.mu_at_floor[c]) {
            r->mu_floor_time_s += s->model->solver.output_interval_s;
            return;
        }
    }
}

/// Instants where a signal jumps or starts (steps, delayed sines): time events, since a
/// root function cannot see a jump out of an identically zero value.
static double next_signal_breakpoint(const dct_sim *s, double t)
{
    double next = INFINITY;
    const dct_model *m = s->model;
    for (int c = 0; c < s->model->clutch_count; ++c) {
        const dct_signal_def *sig = &s->model->clutches[c].force_signal;
        if (s->model->clutches[c].actuation == DCT_ACTUATION_FORCE && sig->kind != DCT_SIGNAL_CONSTANT &&
            sig->start_time_s > t && sig->start_time_s < next) {
            next = sig->start_time_s;
        }
    }
    for (int k = 0; k < m->source_count; ++k) {
        const dct_signal_def *sig = &m->sources[k].signal;
        if (sig->kind != DCT_SIGNAL_CONSTANT && sig->start_time_s > t && sig->start_time_s < next) {
            next = sig->start_time_s;
        }
    }
    return next;
}

/// Tracks the on-coming clutch's lock/slip history for the stick-slip metric.
typedef struct oncoming_tracker {
    bool locked_once;
    bool in_episode;
    bool closed; ///< the count ends with the sync dwell (docs/metrics.md)
} oncoming_tracker;

static void track_peak(const dct_sim *s, dct_sim_result *r, const oncoming_tracker *tk, const double *y)
{
    if (tk->in_episode && !tk->closed && r->episode_count > 0) {
        double w = fabs(slip_of(s, y, s->model->on_coming_clutch));
        dct_slip_episode *e = &r->episodes[r->episode_count - 1];
        if (w > e->peak_slip_radps) {
            e->peak_slip_radps = w;
        }
    }
}

/// State of one dct_sim_run shared by its steps: the integrator, the root bookkeeping
/// and the running sums that become the result at the end.
typedef struct sim_run {
    dct_sim *s;
    const dct_model *model;
    const dct_run_options *options;
    dct_sim_result *r;
    double wall0;
    dct_integ integ;
    double *yd, *qd; ///< the state and the quadratures (integ.yd, integ.qd)
    int dirs[ROOTS_PER_CLUTCH * DCT_MAX_CLUTCHES + 1 + DCT_CONTROL_ROOTS + SYNC_ROOTS];
    int found[ROOTS_PER_CLUTCH * DCT_MAX_CLUTCHES + 1 + DCT_CONTROL_ROOTS + SYNC_ROOTS];
    double t;
    double dt_out;
    long k_out;     ///< index of the next output grid time
    double t_final; ///< moved by the shift command and by synchronisation
    double q_at_command[DCT_Q_FRICTION0 + DCT_MAX_CLUTCHES];
    double q_at_sync[DCT_Q_FRICTION0 + DCT_MAX_CLUTCHES]; ///< at the end of the sync dwell
    oncoming_tracker tk;
    double end_slip_sum;
    long end_slip_n;
    int on;              ///< on-coming clutch, or -1
    int events_in_place; ///< time events handled in a row without a step (a guard)
} sim_run;

/// Frees everything the run owns except the result.
static void free_run(sim_run *rr)
{
    dct_integ_close(&rr->integ);
    free(rr->s);
    rr->s = NULL;
}

/// Clears a (possibly reused) result; the times stay NAN until they happen.
static void reset_result(dct_sim_result *r, const dct_run_options *options)
{
    dct_sim_result_clear(r);
    r->t_command_s = r->t_fill_end_s = r->t_inertia_start_s = r->t_sync_s = r->t_first_lock_s = NAN;
    r->t_handover_s = r->t_engage_s = NAN;
    r->t_sync_confirmed_s = r->t_slip_end_s = r->t_first_reversal_s = NAN;
    r->end_slip_radps = NAN;
    r->rise_rate_bar_per_s = r->max_pressure_bar = NAN;
    r->fidelity = options->fidelity;
}

/// The integrator kind of this run.
static dct_integrator run_integrator(const sim_run *rr)
{
    const dct_solver_def *sv = &rr->s->model->solver;
    if (rr->options->friction_mode == DCT_FRICTION_REGULARISED) {
        return DCT_INTEGRATOR_BDF; // the regularised law is stiff where slip is small
    }
    return rr->s->plant.full ? sv->integrator_full : sv->integrator_fast;
}

/// SUNDIALS context, state and quadrature vectors, and the initial state.
/// On failure the run is freed.
static dct_status create_vectors(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    dct_status st = dct_integ_open(&rr->integ, run_integrator(rr), s->plant.n_state, s->n_quad);
    if (st != DCT_OK) {
        free_run(rr);
        return dct_sim_fail(r, st, st == DCT_ERR_NOMEM ? "out of memory" : "SUNContext_Create failed");
    }
    rr->yd = rr->integ.yd;
    rr->qd = rr->integ.qd;
    char msg[400] = "initial state failed";
    st = dct_init_state(s, rr->yd, msg, sizeof msg);
    if (st != DCT_OK) {
        r->status = st;
        snprintf(r->message, sizeof r->message, "%s", msg);
        free_run(rr);
        return st;
    }
    dct_sim_init_control(s, rr->yd); // the filters start at the preloaded speeds
    return DCT_OK;
}

/// Integrator, solvers, roots and quadratures. On failure the run is freed.
static dct_status setup_integrator(sim_run *rr)
{
    dct_sim *s = rr->s;
    const dct_solver_def *sv = &s->model->solver;
    const dct_integ_callbacks cb = {rhs, quad_rhs, rhs_with_quad, roots, error_weights, integrator_error_handler, s};
    root_directions(s, rr->dirs);
    set_tolerances(s, s->plant.n_state + s->n_quad); // CVODES takes the ledger's from the first of them
    char err[160];
    dct_status st =
        dct_integ_start(&rr->integ, &cb, sv, sync_root_base(s) + SYNC_ROOTS, rr->dirs, rr->options->quad_error_control,
                        s->tol_rel[s->plant.n_state], s->tol_abs[s->plant.n_state], err, sizeof err);
    if (st != DCT_OK) {
        dct_sim_fail(rr->r, st, "%s%s%s", err, s->solver_message[0] ? ": " : "", s->solver_message);
        free_run(rr);
        return st;
    }
    return DCT_OK;
}

/// Output grid, trace, start energy and the loop state at t = 0 (first trace row).
/// On failure the run is freed.
static dct_status setup_output(sim_run *rr)
{
    dct_sim *s = rr->s;
    const dct_model *m = s->model;
    const dct_run_options *options = rr->options;
    dct_sim_result *r = rr->r;
    rr->dt_out = m->solver.output_interval_s;
    // Until the shift command the run may last until the latest command plus the give-up
    // time; the trace is sized for the longest run, post-shift window included.
    double t_limit = m->shift.present ? m->shift.settle_time_s * 4.0 + m->shift.max_shift_time_s : m->solver.end_time_s;
    double t_longest = m->shift.present ? m->shift.longest_run_s : t_limit;
    if (options->replay) {
        t_limit = t_longest = options->replay->time_s[options->replay->sample_count - 1]; // the whole recording
    }
    double rows = t_longest / rr->dt_out; // the loader bounds it for the problem's own runs
    if (!(rows <= (double)DCT_PROBLEM_MAX_TRACE_ROWS)) {
        free_run(rr);
        return dct_sim_fail(r, DCT_ERR_VALUE,
                            "a run of %.6g s at an output interval of %.6g s would need %.3g trace rows, at most %d",
                            t_longest, m->solver.output_interval_s, rows, DCT_PROBLEM_MAX_TRACE_ROWS);
    }
    if (options->record_trace) {
        r->trace = make_trace(s, (size_t)rows + 64);
        if (!r->trace) {
            free_run(rr);
            return dct_sim_fail(r, DCT_ERR_NOMEM, "out of memory");
        }
    }
    dct_plant_energy(s->model, &s->plant, rr->yd, &r->energy.kinetic_start_j, &r->energy.potential_start_j);

    rr->t = 0.0;
    rr->k_out = 1;
    rr->t_final = t_limit;
    memset(rr->q_at_command, 0, sizeof rr->q_at_command);
    rr->tk = (oncoming_tracker){false, false, false};
    dct_sync_start(s, r);
    rr->end_slip_sum = 0.0;
    rr->end_slip_n = 0;
    rr->on = rr->model->on_coming_clutch;
    record_row(s, r, rr->t, rr->yd);
    return DCT_OK;
}

/// Next time event after t: a pressure kink, a signal jump, the replayed shift
/// command or a kink of the dead-time-delayed applied pressure.
static double next_time_event(const sim_run *rr)
{
    const dct_sim *s = rr->s;
    const dct_run_options *options = rr->options;
    double t = rr->t;
    double t_bp =
        fmin(s->ctl.active ? dct_control_next_breakpoint(&s->ctl, t) : INFINITY, next_signal_breakpoint(s, t));
    if (options->replay && s->ctl.active && s->ctl.phase == DCT_PHASE_BEFORE) {
        t_bp = fmin(t_bp, fmax(options->replay->shift_command_s, t)); // at t: a command at the start
    }
    if (s->ctl.active && !s->ctl.coordinated && s->plant.effects.hydraulic_dead_time_s > 0.0) {
        // The applied pressure kinks a dead time after the command does (the merged effects).
        double dead = s->plant.effects.hydraulic_dead_time_s;
        double tb = dct_control_next_breakpoint(&s->ctl, t - dead);
        if (tb + dead <= t) { // (t - dead) + dead rounds back onto a kink already passed
            tb = dct_control_next_breakpoint(&s->ctl, tb);
        }
        t_bp = fmin(t_bp, tb + dead);
    }
    return t_bp;
}

/// Integrates to the next output time, time event or end, whichever comes first
/// (a root may stop it earlier). Sets the output target, the time event and the integrator's flag.
static dct_status advance(sim_run *rr, double *t_out, double *t_bp, double *t_sync_ev, int *flag)
{
    dct_sim_result *r = rr->r;
    double t = rr->t;
    // An event exactly on a grid time returns there as a root: its rows stand for that
    // grid sample, and the next target must lie ahead (CVODE refuses tout == t).
    while ((double)rr->k_out * rr->dt_out <= t + 1e-12 * fmax(1.0, t)) {
        ++rr->k_out;
    }
    *t_out = (double)rr->k_out * rr->dt_out;
    *t_bp = next_time_event(rr);
    *t_sync_ev = dct_sync_next_event(&rr->s->sync);
    double t_stop = fmin(fmin(*t_bp, *t_sync_ev), rr->t_final);
    double t_target = fmin(*t_out, t_stop);
    double t_ret = t;
    if (!(t_stop - t > 1e-12 * fmax(1.0, fabs(t)))) {
        // A time event at the current time, to rounding (a replay's shift command at its first
        // sample): taken there without a step, and the integrator restarts after it. Both
        // packages refuse a stop time that is not clearly ahead of theirs.
        if (++rr->events_in_place > 8) {
            return dct_sim_fail(r, DCT_ERR_SOLVER, "the time events at t = %.9g s do not move on", t);
        }
        rr->t = fmax(t, t_stop);
        *flag = DCT_INTEG_IN_PLACE;
        return DCT_OK;
    }
    rr->events_in_place = 0;
    *flag = dct_integ_advance(&rr->integ, t_target, t_stop, &t_ret);
    if (*flag < 0) {
        dct_status st = dct_sim_fail(r, DCT_ERR_SOLVER, "%s failed at t = %.6f s (flag %d)",
                                     rr->integ.kind == DCT_INTEGRATOR_ERK ? "ARKODE" : "CVODE", t_ret, *flag);
        size_t used = strlen(r->message);
        snprintf(r->message + used, sizeof r->message - used, ": %s", rr->s->solver_message);
        return st;
    }
    rr->t = t_ret;
    if (rr->options->wall_time_limit_s > 0.0 && dct_monotonic_s() - rr->wall0 > rr->options->wall_time_limit_s) {
        return dct_sim_fail(r, DCT_ERR_TIMEOUT, "wall-time limit reached at simulated t = %.6f s", rr->t);
    }
    return DCT_OK;
}

/// Starts the shift at the current time (the off-going torque of the last evaluation):
/// records the command and keeps the quadratures there for the shift's friction losses.
/// The caller sets the new end time.
static void command_shift(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    double t = rr->t;
    dct_control_command(rr->model, &s->ctl, &s->plant.friction[rr->model->off_going_clutch], t,
                        s->out.clutch_torque[rr->model->off_going_clutch]);
    dct_control_command_coordinated(rr->model, &s->ctl, s->est.input_torque_nm[DCT_CONTROL_OFF]);
    r->t_command_s = t;
    r->t_fill_end_s = s->ctl.t_fill_end_s;
    dct_integ_sync_quadratures(&rr->integ);
    memcpy(rr->q_at_command, rr->qd, (size_t)s->n_quad * sizeof(double));
    push_event(r, t, -1, DCT_PHASE_BEFORE, DCT_PHASE_FILL, 0.0, 0.0);
    dct_sync_arm(&s->sync, t);
}

/// Changes each clutch's mode as its roots say (a break-away is taken as found, not
/// re-tested) and notes the controller's end of slip. Returns the clutches that broke away.
static unsigned switch_modes_at_root(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    const dct_model *model = rr->model;
    const double *yd = rr->yd;
    double t = rr->t;
    int on = rr->on;
    unsigned forced = 0;
    for (int c = 0; c < model->clutch_count; ++c) {
        const int *f = rr->found + ROOTS_PER_CLUTCH * c;
        if (rr->options->friction_mode == DCT_FRICTION_REGULARISED) {
            if (f[2] != 0 && c == on && fabs(slip_of(s, yd, c)) <= model->clutches[c].lock_tolerance_radps * 1.000001 &&
                isnan(r->t_slip_end_s) && s->ctl.phase != DCT_PHASE_BEFORE) {
                r->t_slip_end_s = t;
            }
            continue;
        }
        switch (s->plant.mode[c]) {
        case DCT_CLUTCH_FREE:
            if (f[0]) {
                double w = slip_of(s, yd, c);
                s->plant.mode[c] = w > 0.0 ? DCT_CLUTCH_SLIP_FWD : w < 0.0 ? DCT_CLUTCH_SLIP_BWD : DCT_CLUTCH_LOCKED;
            }
            break;
        case DCT_CLUTCH_SLIP_FWD:
        case DCT_CLUTCH_SLIP_BWD:
            if (f[1]) {
                s->plant.mode[c] = DCT_CLUTCH_FREE;
            } else if (f[0]) {
                s->plant.mode[c] = DCT_CLUTCH_LOCKED; // tentative: tested by dct_resolve_modes
            }
            if (f[2] && c == on && isnan(r->t_slip_end_s) && s->ctl.phase != DCT_PHASE_BEFORE &&
                fabs(slip_of(s, yd, c)) <= model->clutches[c].lock_tolerance_radps * 1.000001) {
                r->t_slip_end_s = t;
            }
            break;
        case DCT_CLUTCH_LOCKED:
            if (f[2]) {
                s->plant.mode[c] = DCT_CLUTCH_FREE;
            } else if (f[0]) {
                s->plant.mode[c] = DCT_CLUTCH_SLIP_FWD;
                forced |= 1u << c;
            } else if (f[1]) {
                s->plant.mode[c] = DCT_CLUTCH_SLIP_BWD;
                forced |= 1u << c;
            }
            break;
        default:
            break;
        }
    }
    return forced;
}

/// Events for the mode changes of a root, and the on-coming clutch's first lock, end of
/// slip and stick-slip episodes (until the sync dwell ends). Returns whether any mode changed.
static bool record_root_mode_changes(sim_run *rr, const int *before, const double *torque_before)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    double t = rr->t;
    bool changed = false;
    for (int c = 0; c < rr->model->clutch_count; ++c) {
        if (s->plant.mode[c] == before[c]) {
            continue;
        }
        changed = true;
        push_event(r, t, c, before[c], s->plant.mode[c], slip_of(s, rr->yd, c), torque_before[c]);
        ++r->root_events;
        if (c != rr->on || s->ctl.phase == DCT_PHASE_BEFORE) {
            continue;
        }
        if (s->plant.mode[c] == DCT_CLUTCH_LOCKED) {
            if (!rr->tk.locked_once) {
                rr->tk.locked_once = true;
                r->t_first_lock_s = t;
            }
            if (rr->tk.in_episode && !rr->tk.closed && r->episode_count > 0) {
                r->episodes[r->episode_count - 1].end_s = t;
            }
            rr->tk.in_episode = false;
            if (isnan(r->t_slip_end_s)) {
                r->t_slip_end_s = t;
            }
        } else if (before[c] == DCT_CLUTCH_LOCKED && rr->tk.locked_once && !rr->tk.closed) {
            ++r->raw_lock_to_slip;
            push_episode(r, t);
            rr->tk.in_episode = true;
        }
    }
    return changed;
}

/// The controller's end of the inertia phase (phase AFTER, the engine intervention stops):
/// the first time the on-coming slip reached the lock tolerance or locked. This is what the
/// TCU sees; it is not the synchronisation, which needs the stay of confirm_sync.
/// Returns whether the phase changed now.
static bool end_shift_at_sync(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    if (!(s->ctl.active && !isnan(r->t_slip_end_s) && s->ctl.phase != DCT_PHASE_AFTER)) {
        return false;
    }
    int before = s->ctl.phase;
    s->ctl.phase = DCT_PHASE_AFTER;
    s->ctl.t_sync_s = r->t_slip_end_s;
    push_event(r, rr->t, -1, before, DCT_PHASE_AFTER, 0.0, 0.0);
    return true;
}

/// The dwell ends: synchronised. The friction loss and stick-slip count end here; the run ends
/// max(post-shift, shuffle window) after t_sync (a replay: its recording). Plant untouched.
static void confirm_sync(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    if (!dct_sync_confirm_run(s, r, rr->t)) {
        return;
    }
    dct_integ_sync_quadratures(&rr->integ);
    memcpy(rr->q_at_sync, rr->qd, (size_t)s->n_quad * sizeof(double));
    rr->tk.closed = true;
    if (!rr->options->replay) {
        double after = fmax(s->model->shift.post_shift_time_s, s->model->metrics.shuffle_window_s);
        rr->t_final = fmax(r->t_sync_s + after, rr->t);
    }
}

/// A root return: mode switches, the shift command, the event iteration and its
/// events, with a trace row before and after. Sets *reinit when the model changed.
static dct_status handle_root(sim_run *rr, bool *reinit)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    const dct_model *model = rr->model;
    double t = rr->t;
    dct_integ_root_info(&rr->integ, rr->found);
    record_row(s, r, t, rr->yd);
    dct_sim_eval(s, t, rr->yd, NULL);
    int before[DCT_MAX_CLUTCHES];
    double torque_before[DCT_MAX_CLUTCHES];
    for (int c = 0; c < model->clutch_count; ++c) {
        before[c] = s->plant.mode[c];
        torque_before[c] = s->out.clutch_torque[c];
    }
    unsigned forced = switch_modes_at_root(rr);
    bool command_root = rr->found[ROOTS_PER_CLUTCH * model->clutch_count] != 0;
    if (command_root && s->ctl.phase == DCT_PHASE_BEFORE) {
        command_shift(rr);
        rr->t_final = t + s->model->shift.max_shift_time_s;
    }
    if (dct_resolve_modes(s, t, rr->yd, forced) != 0) {
        return dct_sim_fail(r, DCT_ERR_SINGULAR, "locked clutches form a loop at t = %.6f s", t);
    }
    if (record_root_mode_changes(rr, before, torque_before)) {
        *reinit = true;
    }
    // A stick or break-away root whose transition was refused leaves its root function at 0
    // (a clutch exactly at its capacity): without a restart CVODE stops with "root found at and
    // very near t". A restart (CVodeReInit, ERKStepReInit) deactivates a root that is zero at
    // the new start.
    for (int c = 0; c < model->clutch_count; ++c) {
        const int *f = rr->found + ROOTS_PER_CLUTCH * c;
        if ((f[0] || f[1]) && s->plant.mode[c] == before[c]) {
            *reinit = true;
        }
    }
    dct_sync_observe_state(s, t, rr->yd, rr->found + sync_root_base(s));
    if (end_shift_at_sync(rr)) {
        *reinit = true;
    }
    if (command_root) {
        *reinit = true;
    }
    int ctl_event = dct_sim_control_roots(s, rr->found + ROOTS_PER_CLUTCH * model->clutch_count + 1, t);
    r->t_handover_s = s->ctl.t_handover_s;
    r->t_engage_s = s->ctl.t_engage_s;
    if (ctl_event == DCT_PHASE_MICROSLIP) {
        push_event(r, t, -1, DCT_PHASE_INERTIA, DCT_PHASE_MICROSLIP, 0.0, 0.0);
    }
    *reinit = *reinit || ctl_event >= 0;
    record_row(s, r, t, rr->yd);
    return DCT_OK;
}

/// At a time event: the recorded shift command, once its time has come.
static void replay_command(sim_run *rr)
{
    const dct_replay *rp = rr->options->replay;
    if (!rp || rr->s->ctl.phase != DCT_PHASE_BEFORE || !(rr->t >= rp->shift_command_s)) {
        return;
    }
    dct_sim_eval(rr->s, rr->t, rr->yd, NULL);
    command_shift(rr);
    rr->t_final = rp->time_s[rp->sample_count - 1];
}

/// A time event (pressure kink or signal jump): the shift phase, then every clutch
/// whose clamp force vanished or appeared, re-resolved.
static dct_status handle_breakpoint(sim_run *rr)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    const dct_model *model = rr->model;
    const double *yd = rr->yd;
    double t = rr->t;
    int phase_before = s->ctl.phase;
    dct_control_update_phase(&s->ctl, t, model->engine_body >= 0 ? yd[2 * model->engine_body + 1] : 0.0);
    if (s->ctl.phase == DCT_PHASE_INERTIA && phase_before != DCT_PHASE_INERTIA) {
        r->t_inertia_start_s = t;
        push_event(r, t, -1, phase_before, DCT_PHASE_INERTIA, 0.0, 0.0);
    }
    // Free where the clamp force vanished, engaged where it appeared (a tentative lock
    // is tested by dct_resolve_modes). The clamp force is judged just after the kink:
    // a ramp that starts at the kiss point is 0 at t.
    dct_sim_eval(s, t + 1e-9 * fmax(1.0, t), yd, NULL);
    int before_bp[DCT_MAX_CLUTCHES];
    for (int c = 0; c < model->clutch_count; ++c) {
        before_bp[c] = s->plant.mode[c];
        if (rr->options->friction_mode != DCT_FRICTION_EVENTS) {
            continue;
        }
        double w = slip_of(s, yd, c);
        if (s->plant.mode[c] != DCT_CLUTCH_FREE && s->out.clutch_engage[c] <= 0.0) {
            s->plant.mode[c] = DCT_CLUTCH_FREE;
        } else if (s->plant.mode[c] == DCT_CLUTCH_FREE && s->out.clutch_engage[c] > 0.0) {
            s->plant.mode[c] = w > 0.0 ? DCT_CLUTCH_SLIP_FWD : w < 0.0 ? DCT_CLUTCH_SLIP_BWD : DCT_CLUTCH_LOCKED;
        }
    }
    if (dct_resolve_modes(s, t, yd, 0u) != 0) {
        return dct_sim_fail(r, DCT_ERR_SINGULAR, "locked clutches form a loop at t = %.6f s", t);
    }
    for (int c = 0; c < model->clutch_count; ++c) {
        if (s->plant.mode[c] != before_bp[c]) {
            push_event(r, t, c, before_bp[c], s->plant.mode[c], slip_of(s, yd, c), s->out.clutch_torque[c]);
            ++r->root_events;
        }
    }
    dct_sync_observe_state(s, t, yd, NULL);
    return DCT_OK;
}

/// Restarts the integrator at the current time with the new modes' root directions.
static dct_status reinit_solver(sim_run *rr)
{
    dct_integ_sync_quadratures(&rr->integ);
    ++rr->r->reinits;
    dct_integ_add_counters(&rr->integ, rr->r); // a restart zeroes the package's counters
    root_directions(rr->s, rr->dirs);
    if (dct_integ_restart(&rr->integ, rr->t, rr->dirs) != 0) {
        return dct_sim_fail(rr->r, DCT_ERR_SOLVER, "integrator re-initialisation failed at t = %.6f s", rr->t);
    }
    return DCT_OK;
}

/// The integration loop, from t = 0 to t_final (which events move). Returns the first failure.
static dct_status integrate(sim_run *rr)
{
    dct_sim *s = rr->s;
    while (rr->t < rr->t_final) {
        double t_out = 0.0, t_bp = 0.0, t_sync_ev = 0.0;
        int flag = 0;
        dct_status st = advance(rr, &t_out, &t_bp, &t_sync_ev, &flag);
        if (st != DCT_OK) {
            return st;
        }
        bool reinit = flag == DCT_INTEG_IN_PLACE; // the integrator has not reached rr->t
        if (flag == DCT_INTEG_ROOT) {
            st = handle_root(rr, &reinit);
            if (st != DCT_OK) {
                return st;
            }
        }
        if (rr->t >= t_sync_ev) {
            confirm_sync(rr); // bookkeeping only: no re-initialisation
        }
        if (rr->t >= t_bp) {
            replay_command(rr); // the recorded shift command is one of these time events
            st = handle_breakpoint(rr);
            if (st != DCT_OK) {
                return st;
            }
            reinit = true;
        }
        // A root return has written its rows already.
        if (rr->t >= t_out - 1e-12 * fmax(1.0, t_out) && flag != DCT_INTEG_ROOT) {
            record_row(s, rr->r, rr->t, rr->yd);
            track_mu_floor(s, rr->r, rr->t, rr->yd);
            ++rr->k_out;
            dct_sync_observe_state(s, rr->t, rr->yd, NULL);
        }
        if (s->ctl.phase == DCT_PHASE_AFTER && rr->on >= 0) {
            rr->end_slip_sum += fabs(slip_of(s, rr->yd, rr->on));
            ++rr->end_slip_n;
        }
        track_peak(s, rr->r, &rr->tk, rr->yd);
        if (reinit) {
            st = reinit_solver(rr);
            if (st != DCT_OK) {
                return st;
            }
        }
    }
    return DCT_OK;
}

/// Highest mesh-harmonic frequency: harmonics x tooth-pass frequency at the fastest
/// pinion speed of the trace (full fidelity only: fast has no harmonics).
static double max_mesh_frequency(const dct_sim *s, const dct_trace *trace)
{
    const dct_model *model = s->model;
    double f_max = 0.0;
    if (trace && s->plant.full) {
        for (int g = 0; g < model->mesh_count; ++g) {
            const dct_model_mesh *me = &model->meshes[g];
            int col = 1 + me->a;
            double w_max = 0.0;
            for (size_t i = 0; i < trace->row_count; ++i) {
                w_max = fmax(w_max, fabs(dct_trace_at(trace, i, (size_t)col)));
            }
            double f = me->stiffness.harmonics * me->teeth_a * w_max / 60.0;
            f_max = fmax(f_max, f);
        }
    }
    return f_max;
}

/// Energy ledger, end slip, solver counters, mesh frequency and the message of a shift
/// that did not complete; also after a failure, with what was reached. Returns the run's
/// status: a shift that never started is a failure (there is no shift to measure), one
/// that started but did not synchronise is a result.
static dct_status finish_result(sim_run *rr, dct_status st)
{
    dct_sim *s = rr->s;
    dct_sim_result *r = rr->r;
    const double *qd = rr->qd;
    dct_integ_sync_quadratures(&rr->integ);
    dct_plant_energy(s->model, &s->plant, rr->yd, &r->energy.kinetic_end_j, &r->energy.potential_end_j);
    r->energy.source_work_j = qd[DCT_Q_SOURCE];
    r->energy.damping_j = qd[DCT_Q_DAMPING];
    r->energy.road_j = qd[DCT_Q_ROAD];
    r->energy.constraint_j = qd[DCT_Q_CONSTRAINT];
    r->energy.friction_j = 0.0;
    // Friction loss of the shift: to the end of the sync dwell when synchronised.
    const double *q_loss_end = r->synchronised ? rr->q_at_sync : qd;
    for (int c = 0; c < rr->model->clutch_count; ++c) {
        r->energy.friction_j += qd[DCT_Q_FRICTION0 + c];
        r->friction_loss_j[c] = q_loss_end[DCT_Q_FRICTION0 + c] - rr->q_at_command[DCT_Q_FRICTION0 + c];
    }
    dct_sync_finish(s, r, rr->t, rr->options->replay != NULL);
    r->t_end_s = rr->t;
    r->end_slip_radps = rr->end_slip_n > 0 ? rr->end_slip_sum / (double)rr->end_slip_n : NAN;
    dct_integ_add_counters(&rr->integ, rr->r); // the last segment
    r->rhs_calls_seen = s->rhs_calls;
    r->root_calls_seen = s->root_calls;
    r->max_mesh_frequency_hz = max_mesh_frequency(s, r->trace);
    if (st == DCT_OK && s->ctl.active && isnan(r->t_command_s) && !rr->options->replay) {
        double v_end = rr->model->vehicle_body >= 0
                           ? rr->yd[2 * rr->model->vehicle_body + 1] * s->model->vehicle.wheel_radius_m * 3.6
                           : NAN;
        st = dct_sim_fail(
            r, DCT_ERR_NOT_SYNCED,
            "the shift command never came: the vehicle speed was %.4g km/h at the end, t = %.4g s, and never "
            "rose through the upshift speed %.4g km/h",
            v_end, rr->t, s->ctl.upshift_speed_mps * 3.6);
    } else if (st == DCT_OK && s->ctl.active && !r->synchronised) {
        snprintf(r->message, sizeof r->message,
                 "the on-coming clutch did not synchronise within %.3g s of the shift command: %s",
                 s->model->shift.max_shift_time_s, r->sync_reason);
    }
    r->status = st;
    return st;
}

dct_status dct_sim_run(const dct_model *model, const dct_run_options *options, dct_sim_result *r)
{
    sim_run rr;
    memset(&rr, 0, sizeof rr);
    rr.wall0 = dct_monotonic_s();
    rr.model = model;
    rr.options = options;
    rr.r = r;
    reset_result(r, options);
    // Each set-up step frees the run itself when it fails.
    dct_status st = dct_sim_create(model, options, r, &rr.s);
    if (st == DCT_OK) st = create_vectors(&rr);
    if (st == DCT_OK) st = setup_integrator(&rr);
    if (st == DCT_OK) st = setup_output(&rr);
    if (st != DCT_OK) {
        return st;
    }
    st = integrate(&rr);
    st = finish_result(&rr, st);
    free_run(&rr);
    r->wall_time_s = dct_monotonic_s() - rr.wall0;
    return st;
}
