// SPDX-License-Identifier: MIT
/// Life-stage calibration: objective, search set-up and the parallel batch.
#include "dctcal/calibrate.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/clock.h"
#include "dctcal/friction.h"
#include "dctcal/interrupt.h"
#include "dctcal/metrics.h"
#include "dctcal/problem_edit.h"
#include "dctcal/tables.h"

static void cost_terms(const dct_calibration_weights *w, const dct_calibration_reference *r, const dct_eval *e,
                       double terms[4])
{
    terms[0] = w->hub_speed_std * e->hub_speed_std_rpm / r->hub_speed_std_rpm;
    terms[1] = w->stick_slip * (double)e->stick_slip_count / r->stick_slip_count;
    terms[2] = w->friction_loss * e->friction_loss_j / r->friction_loss_J;
    terms[3] = w->shift_time * e->shift_time_s / r->shift_time_s;
}

void dct_calib_cost_terms(const dct_problem *p, const dct_eval *e, double terms[4])
{
    cost_terms(&p->calibration.weights, &p->calibration.reference, e, terms);
}

/// The point's references and limits: its torque level's, else the section's.
static const dct_calibration_reference *point_reference(const dct_problem *p, const dct_calib_point *pt)
{
    return pt->has_level ? &pt->reference : &p->calibration.reference;
}

static const dct_calibration_limits *point_limits(const dct_problem *p, const dct_calib_point *pt)
{
    return pt->has_level ? &pt->limits : &p->calibration.limits;
}

void dct_calib_cost_terms_at(const dct_problem *p, const dct_calib_point *pt, const dct_eval *e, double terms[4])
{
    cost_terms(&p->calibration.weights, point_reference(p, pt), e, terms);
}

/// The cost terms beyond the paper's four (self-excitation, shuffle): weight x metric /
/// reference, and exactly 0 at weight 0 (the default), whatever the metric.
static double extra_cost(const dct_calibration_weights *w, const dct_calibration_reference *r, const dct_metrics *m)
{
    double cost = 0.0;
    if (w->self_excitation != 0.0) {
        cost += w->self_excitation * m->self_excitation_rpm / r->self_excitation_rpm;
    }
    if (w->shuffle != 0.0) {
        cost += w->shuffle * m->shuffle_rpm / r->shuffle_rpm;
    }
    return cost;
}

/// The point reaches the simulation only as its friction parameters (stage or life_km,
/// resolved by the simulator's setup_friction): the batch relies on this to let points with
/// identical friction share one search. A new point-dependent input must join that test
/// (same_friction below).
dct_status dct_calib_evaluate(void *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out)
{
    const dct_calib_objective *obj = ctx;
    const dct_problem *p = obj->problem;
    const dct_calibration_def *cal = &p->calibration;
    dct_run_options opt = dct_run_options_default();
    opt.stage = obj->point.stage[0] ? obj->point.stage : NULL;
    opt.life_km = obj->point.life_km;
    opt.rise_rate_bar_per_s = x[0];
    opt.max_pressure_bar = x[1];
    opt.fidelity = obj->fidelity;
    opt.wall_time_limit_s = obj->eval_wall_limit_s;
    dct_sim_result *r = dct_sim_result_create();
    if (!r) {
        snprintf(out->reason, sizeof out->reason, "out of memory");
        return DCT_ERR_NOMEM;
    }
    dct_status st = dct_sim_run(obj->model, &opt, r);
    dct_metrics m;
    if (st == DCT_OK) {
        st = dct_metrics_compute(obj->model, r, &m);
        if (st != DCT_OK) {
            snprintf(r->message, sizeof r->message, "metrics could not be computed");
        }
    }
    if (st != DCT_OK) {
        snprintf(out->reason, sizeof out->reason, "%.24s: %.120s", dct_status_name(st), r->message);
        dct_sim_result_destroy(r);
        return st;
    }
    // Not synchronised (the honest rule, docs/metrics.md): no metric exists, so the point is
    // infeasible with the search's failure record (cost = failure_penalty, g = one
    // constraint-scale unit) and the run's reason; its metrics never enter a cost.
    if (!m.synchronised) {
        snprintf(out->reason, sizeof out->reason, "not synchronised: %.140s", r->sync_reason);
        dct_sim_result_destroy(r);
        return DCT_ERR_NOT_SYNCED;
    }
    double shift_time = m.shift_time_s;
    out->hub_speed_std_rpm = m.hub_speed_std_rpm;
    out->stick_slip_count = m.stick_slip_count;
    out->friction_loss_j = m.friction_loss_j;
    out->shift_time_s = shift_time;
    const dct_calibration_reference *ref = point_reference(p, &obj->point);
    const dct_calibration_limits *lim = point_limits(p, &obj->point);
    double terms[4];
    cost_terms(&cal->weights, ref, out, terms);
    double extra = extra_cost(&cal->weights, ref, &m);
    out->cost = terms[0] + terms[1] + terms[2] + terms[3] + extra;
    // The surrogate replaces the integer count by a smooth one (docs/calibration.md).
    double h = cal->stick_slip_soft_scale_radps, soft = 0.0;
    for (size_t e = 0; e < r->episode_count; ++e) {
        double pk = r->episodes[e].peak_slip_radps;
        soft += pk * pk / (pk * pk + h * h);
    }
    out->smooth_cost = terms[0] + terms[2] + terms[3] + cal->weights.stick_slip * soft / ref->stick_slip_count + extra;
    out->g[0] = m.friction_loss_j - lim->max_friction_loss_J;
    out->g[1] = shift_time - lim->max_shift_time_s;
    dct_sim_result_destroy(r);
    return DCT_OK;
}

void dct_calib_search_bounds(const dct_problem *p, double lower[DCT_SEARCH_DIM], double upper[DCT_SEARCH_DIM])
{
    lower[0] = p->shift->rise_rate_bar_per_s.min;
    upper[0] = p->shift->rise_rate_bar_per_s.max;
    lower[1] = p->shift->max_pressure_bar.min;
    upper[1] = p->shift->max_pressure_bar.max;
}

void dct_calib_search_problem(dct_calib_objective *obj, const char *problem_key, const char *label,
                              dct_search_problem *out)
{
    const dct_problem *p = obj->problem;
    *out = dct_search_problem_default();
    out->name = problem_key;
    out->stage = label;
    dct_calib_search_bounds(p, out->lower, out->upper);
    // The torque-capacity reserve raises the lowest maximum pressure (docs/calibration.md).
    double reserve = obj->point.reserve_pressure_bar;
    if (obj->point.has_level && isfinite(reserve) && reserve > out->lower[1]) {
        out->lower[1] = reserve;
    }
    out->objective = dct_calib_evaluate;
    out->ctx = obj;
    const dct_calibration_limits *lim = point_limits(p, &obj->point);
    out->constraint_scale[0] = lim->max_friction_loss_J;
    out->constraint_scale[1] = lim->max_shift_time_s;
    out->failure_cost = p->calibration.failure_penalty;
}

double dct_calib_cost_noise_rel(dct_fidelity fidelity)
{
    // 3 x sqrt(2) x the largest relative standard deviation of bench/bench_cost_noise.sh's
    // clusters at that fidelity (5.25e-6 fast, 3.59e-5 full: the final stage), rounded up.
    return fidelity == DCT_FIDELITY_FULL ? 1.6e-4 : 2.3e-5;
}

dct_status dct_calib_search_def(const dct_problem *p, const char *method, dct_fidelity fidelity, dct_search_def *out,
                                char *msg, size_t msg_size)
{
    const dct_calibration_def *c = &p->calibration;
    *out = dct_search_def_default();
    const char *m = method ? method : c->method;
    if (strlen(m) >= sizeof out->method) {
        snprintf(msg, msg_size, "method name '%s' is too long", m);
        return DCT_ERR_VALUE;
    }
    snprintf(out->method, sizeof out->method, "%s", m);
    out->stop.max_evals = c->max_evaluations;
    out->stop.max_wall_s = c->time_limit_s;
    out->seed = c->seed;
    out->warm_start = c->warm_start;
    out->noise_stop = c->noise_stop;
    out->cost_noise_rel = isnan(c->cost_noise_rel) ? dct_calib_cost_noise_rel(fidelity) : c->cost_noise_rel;
    out->grid_n = c->dense_grid[0];
    out->grid_m = c->dense_grid[1];
    // The paper's 3x3 levels (slow/medium/fast x low/medium/high) for "grid:levels".
    const dct_control_range *rr = &p->shift->rise_rate_bar_per_s, *mp = &p->shift->max_pressure_bar;
    out->levels_x0.count = rr->level_count;
    out->levels_x1.count = mp->level_count;
    for (unsigned i = 0; i < rr->level_count && i < 3; ++i) out->levels_x0.value[i] = rr->levels[i];
    for (unsigned i = 0; i < mp->level_count && i < 3; ++i) out->levels_x1.value[i] = mp->levels[i];
    if (strncmp(m, "grid", 4) == 0) {
        out->stop.max_evals =
            out->grid_n * out->grid_m > out->stop.max_evals ? out->grid_n * out->grid_m + 9 : out->stop.max_evals;
    }
    return DCT_OK;
}

dct_status dct_calib_apply_settings(dct_search_def *def, const char *const *settings, size_t count, char *msg,
                                    size_t msg_size)
{
    for (size_t i = 0; i < count; ++i) {
        const char *eq = strchr(settings[i], '=');
        char name[64];
        for (const char *c = settings[i]; *c; ++c) {
            if (*c == '"' || *c == '\\' || (unsigned char)*c < 0x20) {
                snprintf(msg, msg_size,
                         "search setting '%.100s': quotes, backslashes and control characters are not allowed",
                         settings[i]);
                return DCT_ERR_VALUE;
            }
        }
        if (!eq || eq == settings[i] || (size_t)(eq - settings[i]) >= sizeof name) {
            snprintf(msg, msg_size, "search setting '%.100s': expected NAME=VALUE", settings[i]);
            return DCT_ERR_VALUE;
        }
        memcpy(name, settings[i], (size_t)(eq - settings[i]));
        name[eq - settings[i]] = '\0';
        char why[256];
        dct_status st = dct_search_def_set(def, name, eq + 1, why, sizeof why);
        if (st != DCT_OK) {
            snprintf(msg, msg_size, "%s", why);
            return st;
        }
    }
    return DCT_OK;
}

void dct_calib_stage_point(const char *stage, dct_calib_point *out)
{
    memset(out, 0, sizeof *out);
    snprintf(out->label, sizeof out->label, "%s", stage);
    snprintf(out->key, sizeof out->key, "stage:%s", stage);
    snprintf(out->stage, sizeof out->stage, "%s", stage);
    out->life_km = NAN;
}

void dct_calib_life_point(double life_km, dct_calib_point *out)
{
    char km[40];
    dct_number_text(life_km, km, sizeof km); // exact: two life positions never share a label or a key
    memset(out, 0, sizeof *out);
    snprintf(out->label, sizeof out->label, "life_%skm", km);
    snprintf(out->key, sizeof out->key, "life:%s", km);
    out->life_km = life_km;
}

/// Friction of the on-coming clutch (where the points come from); -1 if unresolved.
static int oncoming_friction(const dct_problem *p)
{
    int on = dct_problem_clutch_index(p, p->shift->on_coming_clutch);
    return on < 0 ? -1 : dct_problem_friction_index(p, p->clutches[on].friction);
}

dct_status dct_calib_points(const dct_problem *p, dct_calib_point **points, size_t *count)
{
    *points = NULL;
    *count = 0;
    int f = oncoming_friction(p);
    if (f < 0) {
        return DCT_ERR_REFERENCE;
    }
    const dct_friction_def *fr = &p->frictions[f];
    size_t n = (size_t)fr->stage_count + p->calibration.life_point_count;
    dct_calib_point *pts = calloc(n ? n : 1, sizeof *pts);
    if (!pts) {
        return DCT_ERR_NOMEM;
    }
    size_t k = 0;
    for (unsigned s = 0; s < fr->stage_count; ++s) {
        dct_calib_stage_point(fr->stages[s].name, &pts[k++]);
    }
    for (unsigned i = 0; i < p->calibration.life_point_count; ++i) {
        dct_calib_life_point(p->calibration.life_points_km[i], &pts[k++]);
    }
    *points = pts;
    *count = n;
    return DCT_OK;
}

static bool table_identifier(const char *s)
{
    if (!*s) {
        return false;
    }
    for (const char *c = s; *c; ++c) {
        if (!((*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') || *c == '_')) {
            return false;
        }
    }
    return true;
}

static dct_status point_refused(char *msg, size_t msg_size, const char *file, const char *key, const char *value,
                                const char *expected)
{
    snprintf(msg, msg_size, "%s: key '%s': value '%s': expected %s", file, key, value, expected);
    return DCT_ERR_VALUE;
}

dct_status dct_calib_points_check(const dct_problem *p, const char *file, const dct_calib_point *points, size_t count,
                                  char *msg, size_t msg_size)
{
    int f = oncoming_friction(p);
    char key[96], why[256], a[32], b[32];
    unsigned stage_index = 0, life_index = 0;
    for (size_t i = 0; i < count; ++i) {
        const dct_calib_point *pt = &points[i];
        if (!pt->stage[0]) {
            continue;
        }
        snprintf(key, sizeof key, "frictions[%d].stages[%u].name", f, stage_index++);
        if (!table_identifier(pt->stage)) {
            return point_refused(msg, msg_size, file, key, pt->stage,
                                 "a name of [A-Za-z0-9_]+ (it becomes part of DCM/CDFX names, file names and JSON)");
        }
        if (strcmp(pt->stage, "Life") == 0) {
            return point_refused(msg, msg_size, file, key, pt->stage,
                                 "another name: the life curves are named <prefix>_<quantity>_Life");
        }
        for (size_t j = 0; j < count; ++j) {
            if (!points[j].stage[0] && strcmp(points[j].label, pt->stage) == 0) {
                char km[40];
                dct_number_text(points[j].life_km, km, sizeof km);
                snprintf(why, sizeof why,
                         "another name: the life point at %s km is labelled '%s' too (in the "
                         "progress output and full_fidelity_check.csv)",
                         km, points[j].label);
                return point_refused(msg, msg_size, file, key, pt->stage, why);
            }
        }
    }
    for (size_t i = 0; i < count; ++i) {
        if (points[i].stage[0]) {
            continue;
        }
        for (size_t j = 0; j < i; ++j) {
            if (points[j].stage[0]) {
                continue;
            }
            snprintf(a, sizeof a, "%.*g", DCT_TABLES_SIGNIFICANT_DIGITS, points[i].life_km);
            snprintf(b, sizeof b, "%.*g", DCT_TABLES_SIGNIFICANT_DIGITS, points[j].life_km);
            if (strcmp(a, b) == 0) {
                snprintf(key, sizeof key, "calibration.life_points_km[%u]", life_index);
                snprintf(why, sizeof why,
                         "life points that differ within %d significant digits (the tables print "
                         "this one as %s km, like an earlier point)",
                         DCT_TABLES_SIGNIFICANT_DIGITS, a);
                char value[40];
                dct_number_text(points[i].life_km, value, sizeof value);
                return point_refused(msg, msg_size, file, key, value, why);
            }
        }
        ++life_index;
    }
    return DCT_OK;
}

/* ---- the batch ---- */

typedef struct batch_shared {
    const dct_calib_batch *b;
    dct_calib_task *tasks;
    size_t task_count;
    size_t run_count;   ///< tasks that run a search (the others share one)
    size_t next_task;   ///< guarded by lock: tasks handed to a worker so far
    size_t *order;      ///< task_count entries: indices of the tasks that run, most expensive first
    bool *started;      ///< guarded by lock: order[i] has been handed to a worker
    size_t runs_done;   ///< guarded by lock: of the run_count
    size_t tasks_done;  ///< guarded by lock: all tasks, sharing ones included
    size_t evaluations; ///< guarded by lock
    bool failed;
    bool store_failed; ///< guarded by lock: a store write failed, start no new task
    pthread_mutex_t lock;
    pthread_cond_t changed;
    size_t reported; ///< tasks already passed to the progress callback (calling thread only)
} batch_shared;

/// Counts real evaluations for the scheduler's progress, then calls the real objective.
typedef struct counting_ctx {
    dct_calib_objective obj;
    dct_calib_eval_fn on_eval;
    void *user;
} counting_ctx;

static dct_status counting_evaluate(void *ctx, const double x[DCT_SEARCH_DIM], dct_eval *out)
{
    counting_ctx *c = ctx;
    dct_status st = dct_calib_evaluate(&c->obj, x, out);
    if (c->on_eval) {
        c->on_eval(c->user);
    }
    return st;
}

/// The thread batch's evaluation counter.
static void count_evaluation(void *user)
{
    batch_shared *sh = user;
    pthread_mutex_lock(&sh->lock);
    ++sh->evaluations;
    pthread_mutex_unlock(&sh->lock);
}

static const char *fidelity_name(dct_fidelity f)
{
    return f == DCT_FIDELITY_FULL ? "full" : "fast";
}

/// A store write failed: the task fails with the store's message and no new task starts
/// (the evaluations could not be kept for --resume, and the disk is likely full).
static void store_failure(const dct_calib_batch *b, dct_calib_task *t, bool *store_failed)
{
    char why[200];
    dct_evalstore_last_error(b->store, why, sizeof why);
    t->status = DCT_ERR_IO;
    snprintf(t->message, sizeof t->message, "cannot write the evaluation store, the run stops: %s", why);
    *store_failed = true;
}

/// Re-simulates the optimum at full fidelity, through the store (resume never recomputes it).
static void verify_full(const dct_calib_batch *b, dct_calib_task *t, const char *problem_key, bool *store_failed)
{
    if (!t->search.found) {
        return;
    }
    char label[DCT_CALIB_KEY_MAX + 8];
    snprintf(label, sizeof label, "%s@full", t->point.key);
    bool found = false;
    if (b->store && b->resume) {
        dct_evalstore_get(b->store, problem_key, label, t->search.best.x, &t->full, &found);
    }
    if (!found) {
        dct_calib_objective obj = {b->problem, t->model ? t->model : b->model, t->point, DCT_FIDELITY_FULL, 0.0};
        dct_eval e;
        memset(&e, 0, sizeof e);
        e.x[0] = t->search.best.x[0];
        e.x[1] = t->search.best.x[1];
        e.hub_speed_std_rpm = e.friction_loss_j = e.shift_time_s = e.cost = e.smooth_cost = NAN;
        double t0 = dct_monotonic_s();
        e.status = dct_calib_evaluate(&obj, e.x, &e);
        e.wall_s = dct_monotonic_s() - t0;
        e.feasible = e.status == DCT_OK && e.g[0] <= 0.0 && e.g[1] <= 0.0;
        if (e.status != DCT_OK) {
            e.cost = e.smooth_cost = b->problem->calibration.failure_penalty;
        }
        t->full = e;
        if (b->store && dct_evalstore_put(b->store, problem_key, label, &e) != DCT_OK) {
            store_failure(b, t, store_failed);
            return;
        }
    }
    t->have_full = true;
}

dct_status dct_calib_run_task(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, size_t k,
                              dct_calib_eval_fn on_eval, void *user)
{
    dct_calib_task *t = &tasks[k];
    (void)task_count; // the warm starts (t->warm_from) index into tasks
    bool store_failed = false;
    const dct_problem *p = b->problem;
    counting_ctx cctx = {{b->problem, t->model ? t->model : b->model, t->point, b->fidelity, 120.0}, on_eval, user};
    char label[DCT_CALIB_KEY_MAX + 8];
    snprintf(label, sizeof label, "%s@%s", t->point.key, fidelity_name(b->fidelity));
    dct_search_problem sp;
    dct_calib_search_problem(&cctx.obj, b->problem_key, label, &sp);
    sp.objective = counting_evaluate;
    sp.ctx = &cctx;
    sp.interrupt = b->interrupt;
    // Warm start: the optima of the tasks the graph names, nothing else (they are done).
    dct_eval seeds[DCT_CALIB_WARM_MAX];
    size_t seed_count = 0;
    for (unsigned i = 0; i < t->warm_from_count && i < DCT_CALIB_WARM_MAX; ++i) {
        const dct_calib_task *from = &tasks[t->warm_from[i]];
        if (from->status == DCT_OK && from->search.found) seeds[seed_count++] = from->search.best;
    }
    sp.seeds = seed_count ? seeds : NULL;
    sp.seed_count = seed_count;
    dct_search_def def;
    t->status =
        dct_calib_search_def(p, t->method ? t->method : b->method, b->fidelity, &def, t->message, sizeof t->message);
    if (t->status == DCT_OK) {
        t->status = dct_calib_apply_settings(&def, b->settings, b->setting_count, t->message, sizeof t->message);
    }
    // The paper's levels of the maximum pressure below the torque-capacity reserve are raised
    // to it: a level the clutch cannot hold the torque at is no calibration.
    for (unsigned i = 0; i < def.levels_x1.count; ++i) {
        def.levels_x1.value[i] = fmin(fmax(def.levels_x1.value[i], sp.lower[1]), sp.upper[1]);
    }
    dct_search_cache *cache = NULL;
    if (t->status == DCT_OK) {
        cache = dct_search_cache_create(1024);
        t->status = cache ? DCT_OK : DCT_ERR_NOMEM;
    }
    if (t->status == DCT_OK && b->store && b->resume) {
        t->status = dct_evalstore_load(b->store, b->problem_key, label, cache, false, NULL);
        if (t->status != DCT_OK) {
            snprintf(t->message, sizeof t->message, "cannot read the evaluation store for %s", label);
        }
    }
    if (t->status == DCT_OK) {
        t->status = dct_search_run(&sp, &def, cache, b->store, &t->search);
        if (t->search.n_store_errors > 0) {
            store_failure(b, t, &store_failed);
        } else if (t->status != DCT_OK) {
            snprintf(t->message, sizeof t->message, "search %s failed on %s (%s)", def.method, label,
                     dct_status_name(t->status));
        } else if (t->search.stop_reason == DCT_SEARCH_STOP_INTERRUPTED) {
            t->status = DCT_ERR_TIMEOUT;
            snprintf(t->message, sizeof t->message, "%s interrupted", label);
        }
    }
    if (t->status == DCT_OK && b->verify_full && b->fidelity != DCT_FIDELITY_FULL &&
        !dct_interrupt_is_set(b->interrupt)) {
        verify_full(b, t, b->problem_key, &store_failed);
    }
    dct_search_cache_destroy(cache);
    return store_failed ? DCT_ERR_IO : DCT_OK;
}

/// Hands a finished search to the tasks that share it (deep copies: each task owns its
/// result). Called without the lock: only this worker touches those tasks until done.
void dct_calib_share_result(dct_calib_task *tasks, size_t task_count, size_t k)
{
    const dct_calib_task *src = &tasks[k];
    for (size_t j = 0; j < task_count; ++j) {
        dct_calib_task *t = &tasks[j];
        if (t->same_as != (int)k) {
            continue;
        }
        t->status = src->status;
        if (src->status != DCT_OK) {
            snprintf(t->message, sizeof t->message, "%.150s (search shared with %.60s)", src->message,
                     src->point.label);
        }
        if (dct_search_result_copy(&t->search, &src->search) != DCT_OK && t->status == DCT_OK) {
            t->status = DCT_ERR_NOMEM;
            snprintf(t->message, sizeof t->message, "out of memory copying the result of %s", src->point.label);
        }
        t->full = src->full;
        t->have_full = src->have_full;
    }
}

/// Under the lock: the first task in the longest-first order not yet started whose warm_from
/// tasks are all done; (size_t)-1 if none is ready.
static size_t next_ready(const batch_shared *sh)
{
    for (size_t i = 0; i < sh->run_count; ++i) {
        if (sh->started[i]) continue;
        const dct_calib_task *t = &sh->tasks[sh->order[i]];
        bool ready = true;
        for (unsigned w = 0; w < t->warm_from_count && ready; ++w) ready = sh->tasks[t->warm_from[w]].done;
        if (ready) return i;
    }
    return (size_t)-1;
}

/// Under the lock: waits for the next ready task (a finished search may free one); false
/// when the batch stops (all started, interrupted or the store failed).
static bool take_task(batch_shared *sh, size_t *k)
{
    for (;;) {
        if (sh->next_task >= sh->run_count || dct_interrupt_is_set(sh->b->interrupt) || sh->store_failed) {
            return false;
        }
        size_t i = next_ready(sh);
        if (i != (size_t)-1) {
            sh->started[i] = true;
            ++sh->next_task;
            *k = sh->order[i];
            return true;
        }
        // Timed: an interrupt raised by a signal handler broadcasts nothing.
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        until.tv_nsec += 250000000L;
        if (until.tv_nsec >= 1000000000L) {
            until.tv_nsec -= 1000000000L;
            until.tv_sec += 1;
        }
        pthread_cond_timedwait(&sh->changed, &sh->lock, &until);
    }
}

static void *worker(void *arg)
{
    batch_shared *sh = arg;
    for (;;) {
        pthread_mutex_lock(&sh->lock);
        size_t k = 0;
        bool stop = !take_task(sh, &k);
        pthread_mutex_unlock(&sh->lock);
        if (stop) {
            break;
        }
        bool store_failed = dct_calib_run_task(sh->b, sh->tasks, sh->task_count, k, count_evaluation, sh) == DCT_ERR_IO;
        dct_calib_share_result(sh->tasks, sh->task_count, k);
        pthread_mutex_lock(&sh->lock);
        sh->store_failed = sh->store_failed || store_failed;
        ++sh->runs_done;
        for (size_t j = 0; j < sh->task_count; ++j) {
            if (j == k || sh->tasks[j].same_as == (int)k) {
                sh->tasks[j].done = true;
                ++sh->tasks_done;
                sh->failed = sh->failed || sh->tasks[j].status != DCT_OK;
            }
        }
        pthread_cond_broadcast(&sh->changed);
        pthread_mutex_unlock(&sh->lock);
    }
    return NULL;
}

static void report_progress(batch_shared *sh, double t0)
{
    const dct_calib_batch *b = sh->b;
    if (!b->progress) {
        return;
    }
    dct_calib_progress pr;
    pthread_mutex_lock(&sh->lock);
    pr.tasks_done = sh->tasks_done;
    pr.task_count = sh->task_count;
    pr.evaluations = sh->evaluations;
    pthread_mutex_unlock(&sh->lock);
    pr.expected_evaluations =
        sh->run_count * (b->problem->calibration.max_evaluations + 1u); // shared ones cost nothing
    pr.elapsed_s = dct_monotonic_s() - t0;
    // Finished tasks are reported in index order, so logs read the same whatever the threads.
    for (;;) {
        pthread_mutex_lock(&sh->lock);
        bool next_done = sh->reported < sh->task_count && sh->tasks[sh->reported].done;
        pthread_mutex_unlock(&sh->lock);
        if (!next_done) {
            break;
        }
        b->progress(b->progress_user, &pr, &sh->tasks[sh->reported]);
        ++sh->reported;
    }
    b->progress(b->progress_user, &pr, NULL);
}

/// Midpoint of a stage's life range (km), 0 if unknown.
static double stage_midpoint_km(const dct_problem *p, const char *stage)
{
    for (unsigned f = 0; f < p->friction_count; ++f) {
        for (unsigned s = 0; s < p->frictions[f].stage_count; ++s) {
            const dct_friction_stage_def *st = &p->frictions[f].stages[s];
            if (strcmp(st->name, stage) == 0) {
                return 0.5 * (st->life_start_km + st->life_end_km);
            }
        }
    }
    return 0.0;
}

/// Friction parameters of clutch c at a point (the simulator's own resolution).
static dct_status point_friction(const dct_problem *p, unsigned c, const dct_calib_point *pt, dct_friction_params *out)
{
    int f = dct_problem_friction_index(p, p->clutches[c].friction);
    if (f < 0) {
        return DCT_ERR_REFERENCE;
    }
    return dct_friction_resolve(&p->frictions[f], pt->stage, pt->life_km, out);
}

static bool same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

/// True when two points give every clutch bit-identical friction: the simulations, and so
/// the searches, are then the same (a life point on a stage's plateau is that stage).
static bool same_friction(const dct_problem *p, const dct_calib_point *a, const dct_calib_point *b)
{
    if (a->has_level != b->has_level || (a->has_level && a->level != b->level)) {
        return false; // another torque level is another shift
    }
    for (unsigned c = 0; c < p->clutch_count; ++c) {
        dct_friction_params fa, fb;
        if (point_friction(p, c, a, &fa) != DCT_OK || point_friction(p, c, b, &fb) != DCT_OK) {
            return false; // let the search report the error
        }
        if (fa.law != fb.law || !same_bits(fa.mu_s, fb.mu_s) || !same_bits(fa.k_per_mps, fb.k_per_mps) ||
            !same_bits(fa.mu_k, fb.mu_k) || !same_bits(fa.alpha_s_per_m, fb.alpha_s_per_m) ||
            !same_bits(fa.peak, fb.peak) || !same_bits(fa.mu_min, fb.mu_min)) {
            return false;
        }
    }
    return true;
}

static const char *task_method(const dct_calib_batch *b, const dct_calib_task *t)
{
    const char *m = t->method ? t->method : b->method;
    return m ? m : b->problem->calibration.method;
}

dct_status dct_calib_plan(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, size_t *order,
                          size_t *run_count)
{
    double *weight = calloc(task_count ? task_count : 1, sizeof *weight);
    if (!weight) {
        return DCT_ERR_NOMEM;
    }
    // A point whose friction equals an earlier one's shares that search (first one wins,
    // so the sharing is the same whatever the threads or ranks).
    const dct_problem *p = b->problem;
    for (size_t k = 0; k < task_count; ++k) {
        tasks[k].same_as = -1;
        for (size_t j = 0; j < k && tasks[k].same_as < 0; ++j) {
            if (tasks[j].same_as < 0 && strcmp(task_method(b, &tasks[j]), task_method(b, &tasks[k])) == 0 &&
                same_friction(p, &tasks[j].point, &tasks[k].point)) {
                tasks[k].same_as = (int)j;
            }
        }
    }
    dct_calib_graph(b, tasks, task_count);
    // Late-life points simulate judder and tend to take longest (results/bench_calibrate.md):
    // start them first so the cores finish closer together. The order changes only the
    // schedule, never a result.
    size_t n_run = 0;
    for (size_t k = 0; k < task_count; ++k) {
        weight[k] = tasks[k].point.life_km;
        if (isnan(weight[k])) {
            weight[k] = stage_midpoint_km(p, tasks[k].point.stage);
        }
        // A higher torque slips longer: at equal life it starts first.
        weight[k] += tasks[k].point.has_level ? 1e-3 * tasks[k].point.input_torque_nm : 0.0;
        if (tasks[k].same_as < 0) {
            order[n_run++] = k;
        }
    }
    for (size_t i = 1; i < n_run; ++i) {
        for (size_t j = i; j > 0 && weight[order[j]] > weight[order[j - 1]]; --j) {
            size_t tmp = order[j];
            order[j] = order[j - 1];
            order[j - 1] = tmp;
        }
    }
    for (size_t k = 0; k < task_count; ++k) {
        memset(&tasks[k].search, 0, sizeof tasks[k].search);
        tasks[k].status = DCT_OK;
        tasks[k].message[0] = '\0';
        tasks[k].done = tasks[k].have_full = false;
    }
    free(weight);
    *run_count = n_run;
    return DCT_OK;
}

dct_status dct_calib_run_batch(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, char *msg,
                               size_t msg_size)
{
    batch_shared sh;
    memset(&sh, 0, sizeof sh);
    sh.b = b;
    sh.tasks = tasks;
    sh.task_count = task_count;
    sh.order = calloc(task_count ? task_count : 1, sizeof *sh.order);
    sh.started = calloc(task_count ? task_count : 1, sizeof *sh.started);
    if (!sh.order || !sh.started || dct_calib_plan(b, tasks, task_count, sh.order, &sh.run_count) != DCT_OK) {
        free(sh.order);
        free(sh.started);
        snprintf(msg, msg_size, "out of memory for a batch of %zu points", task_count);
        return DCT_ERR_NOMEM;
    }
    pthread_mutex_init(&sh.lock, NULL);
    pthread_cond_init(&sh.changed, NULL);
    unsigned n_threads = b->threads >= 1 ? b->threads : 1;
    if (n_threads > sh.run_count) {
        n_threads = (unsigned)sh.run_count;
    }
    pthread_t threads[64];
    if (n_threads > 64) {
        n_threads = 64;
    }
    double t0 = dct_monotonic_s();
    unsigned started = 0;
    for (unsigned i = 0; i < n_threads; ++i) {
        if (pthread_create(&threads[i], NULL, worker, &sh) == 0) {
            ++started;
        }
    }
    if (started == 0) {
        worker(&sh); // no threads to be had: run here
    }
    // The calling thread draws the progress while the workers run.
    pthread_mutex_lock(&sh.lock);
    // Interrupted or stopped by a store failure: wait only for the searches in flight.
    while (sh.tasks_done < task_count &&
           !((dct_interrupt_is_set(b->interrupt) || sh.store_failed) && sh.next_task == sh.runs_done)) {
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        until.tv_nsec += 250000000L;
        if (until.tv_nsec >= 1000000000L) {
            until.tv_nsec -= 1000000000L;
            until.tv_sec += 1;
        }
        pthread_cond_timedwait(&sh.changed, &sh.lock, &until);
        pthread_mutex_unlock(&sh.lock);
        report_progress(&sh, t0);
        pthread_mutex_lock(&sh.lock);
    }
    pthread_mutex_unlock(&sh.lock);
    for (unsigned i = 0; i < started; ++i) {
        pthread_join(threads[i], NULL);
    }
    report_progress(&sh, t0);
    pthread_mutex_destroy(&sh.lock);
    pthread_cond_destroy(&sh.changed);
    free(sh.order);
    free(sh.started);
    if (sh.store_failed) {
        for (size_t k = 0; k < task_count; ++k) {
            if (tasks[k].status == DCT_ERR_IO && tasks[k].same_as < 0) {
                snprintf(msg, msg_size, "%s", tasks[k].message);
                break;
            }
        }
        return DCT_ERR_IO;
    }
    if (dct_interrupt_is_set(b->interrupt)) {
        size_t finished = 0; // a point whose search the interrupt cut is done, not finished
        for (size_t k = 0; k < task_count; ++k) {
            const dct_calib_task *root = tasks[k].same_as >= 0 ? &tasks[tasks[k].same_as] : &tasks[k];
            finished +=
                tasks[k].done && root->status == DCT_OK && root->search.stop_reason != DCT_SEARCH_STOP_INTERRUPTED;
        }
        snprintf(msg, msg_size,
                 "interrupted: %zu of %zu points finished; every finished evaluation is stored, "
                 "run again with --resume",
                 finished, task_count);
        return DCT_ERR_TIMEOUT;
    }
    for (size_t k = 0; k < task_count; ++k) {
        if (tasks[k].status != DCT_OK) {
            snprintf(msg, msg_size, "%s", tasks[k].message);
            return tasks[k].status;
        }
    }
    return DCT_OK;
}

void dct_calib_tasks_clear(dct_calib_task *tasks, size_t task_count)
{
    for (size_t k = 0; k < task_count; ++k) {
        dct_search_result_clear(&tasks[k].search);
    }
}

// FNV-1a with this offset basis (not the published 14695981039346656037): the stores made so
// far are keyed by it, so it stays.
#define CALIB_FNV_BASIS 1469598103934665603ULL
#define CALIB_FNV_PRIME 1099511628211ULL

void dct_calib_bytes_hash(const unsigned char *bytes, size_t len, char out[17])
{
    unsigned long long h = CALIB_FNV_BASIS;
    for (size_t i = 0; i < len; ++i) h = (h ^ bytes[i]) * CALIB_FNV_PRIME;
    snprintf(out, 17, "%016llx", h);
}

dct_status dct_calib_file_hash(const char *path, char out[17])
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return DCT_ERR_IO;
    }
    unsigned long long h = CALIB_FNV_BASIS;
    for (int c; (c = fgetc(f)) != EOF;) h = (h ^ (unsigned char)c) * CALIB_FNV_PRIME;
    fclose(f);
    snprintf(out, 17, "%016llx", h);
    return DCT_OK;
}
