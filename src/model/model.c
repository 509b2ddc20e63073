// SPDX-License-Identifier: MIT
/// Compiles a validated problem into the indexed, immutable model.
#include "dctcal/model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/signal.h"
#include "model/model_impl.h"

static void copy_name(char *dst, const char *src)
{
    snprintf(dst, DCT_NAME_MAX, "%s", src ? src : "");
}

static int find_body(const dct_problem *p, const char *name)
{
    return dct_problem_body_index(p, name);
}

static double *copy_doubles(const double *src, size_t n)
{
    double *d = malloc((n ? n : 1) * sizeof *d);
    if (d && n) {
        memcpy(d, src, n * sizeof *d);
    }
    return d;
}

static char *copy_text(const char *src)
{
    size_t n = src ? strlen(src) : 0;
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, src ? src : "", n);
        d[n] = '\0';
    }
    return d;
}

static void free_engine(dct_engine_def *e)
{
    for (unsigned r = 0; e->map && r < e->map_count; ++r) {
        free(e->map[r].torque_nm);
    }
    free(e->map);
    free(e->speed_axis_rpm);
    memset(e, 0, sizeof *e);
}

static void free_frictions(dct_model *m)
{
    for (int f = 0; m->frictions && f < m->friction_count; ++f) {
        for (unsigned s = 0; m->frictions[f].stages && s < m->frictions[f].stage_count; ++s) {
            free(m->frictions[f].stages[s].name);
        }
        free(m->frictions[f].stages);
        free(m->frictions[f].name);
    }
    free(m->frictions);
    m->frictions = NULL;
}

static void free_note(dct_model_key_note *n)
{
    free(n->before);
    free(n->after);
    n->before = n->after = NULL;
}

void dct_model_destroy(dct_model *model)
{
    if (!model) {
        return;
    }
    free(model->bodies);
    free(model->shafts);
    free(model->clutches);
    free(model->meshes);
    free(model->sources);
    free_frictions(model);
    free_engine(&model->engine);
    free_note(&model->settle_time_note);
    free_note(&model->holding_pressure_note);
    free(model);
}

/// Torsional equivalent mass of a mesh along its line of action: (J_a/r_a^2)(J_b/r_b^2)/(sum).
static double mesh_equivalent_mass(double ja, double ra, double jb, double rb)
{
    double ma = ja / (ra * ra), mb = jb / (rb * rb);
    return ma * mb / (ma + mb);
}

static int compile_mesh(const dct_problem *p, unsigned index, dct_model *m, dct_model_mesh *out, char *err,
                        size_t err_size)
{
    const dct_mesh_def *d = &p->meshes[index];
    copy_name(out->name, d->name);
    out->a = find_body(p, d->driver);
    out->b = find_body(p, d->driven);
    out->teeth_a = d->driver_teeth;
    out->teeth_b = d->driven_teeth;
    double alpha = d->pressure_angle_deg * DCT_PI / 180.0;
    double module_m = d->normal_module_mm * 1e-3;
    // Lever arms along the line of action are the base-circle radii.
    out->radius_a_m = 0.5 * d->driver_teeth * module_m * cos(alpha);
    out->radius_b_m = 0.5 * d->driven_teeth * module_m * cos(alpha);
    double eps = d->contact_ratio > 0.0 ? d->contact_ratio
                                        : dct_mesh_contact_ratio(d->driver_teeth, d->driven_teeth, d->normal_module_mm,
                                                                 d->pressure_angle_deg);
    dct_status st = dct_mesh_stiffness_init(d->single_pair_stiffness_n_per_m, d->double_pair_stiffness_n_per_m, eps,
                                            d->harmonics, &out->stiffness);
    if (st != DCT_OK) { // the loader checks all of this; a guard for hand-made problems
        char path[64], shown[64];
        snprintf(path, sizeof path, "meshes[%u].contact_ratio", index);
        snprintf(shown, sizeof shown, "%.4g (computed)", eps);
        dct_problem_key_message(p, path, shown, err, err_size,
                                "a contact ratio in (1, 2) and 0 < single_pair_stiffness_n_per_m <= "
                                "double_pair_stiffness_n_per_m");
        return -1;
    }
    double meq = mesh_equivalent_mass(m->bodies[out->a].inertia_kgm2, out->radius_a_m, m->bodies[out->b].inertia_kgm2,
                                      out->radius_b_m);
    out->damping_ns_per_m = 2.0 * d->damping_ratio * sqrt(out->stiffness.mean_n_per_m * meq);
    out->backlash_half_m = 0.5e-6 * d->backlash_um; // j_n along the line of action: the dead zone is +-j_n/2
    dct_mesh_te_init(d->te_amplitude_m, d->te_phase_rad, d->te_amplitude_count, &out->te);
    double phi = d->line_of_action_angle_deg * DCT_PI / 180.0;
    out->sin_phi = sin(phi);
    out->cos_phi = cos(phi);
    return 0;
}

static void compile_clutch(const dct_problem *p, const dct_clutch_def *d, dct_model_clutch *out)
{
    copy_name(out->name, d->name);
    out->a = find_body(p, d->from);
    out->b = find_body(p, d->to);
    out->actuation = d->actuation;
    out->friction = dct_problem_friction_index(p, d->friction);
    out->lock_tolerance_radps = d->lock_tolerance_radps;
    out->kiss_point_bar = d->kiss_point_bar;
    out->max_line_pressure_bar = d->max_line_pressure_bar;
    out->max_normal_force_n = d->max_normal_force_n;
    out->force_signal = d->force_signal;
    if (d->actuation == DCT_ACTUATION_PRESSURE) {
        double ro = d->lining_outer_radius_m, ri = d->lining_inner_radius_m;
        // eq. (9): R = 2(Ro^3-Ri^3)/(3(Ro^2-Ri^2)), torque per newton = R*z.
        double r_eq = 2.0 * (ro * ro * ro - ri * ri * ri) / (3.0 * (ro * ro - ri * ri));
        out->arm_m = d->torque_arm_m > 0.0 ? d->torque_arm_m : r_eq * d->friction_faces;
        // eq. (10): R' = 3(Ro^4-Ri^4)/(4(Ro^3-Ri^3)) converts slip speed to sliding speed.
        out->sliding_radius_m = 3.0 * (pow(ro, 4) - pow(ri, 4)) / (4.0 * (pow(ro, 3) - pow(ri, 3)));
        double rpo = d->piston_outer_radius_m, rpi = d->piston_inner_radius_m;
        out->piston_area_m2 = DCT_PI * (rpo * rpo - rpi * rpi);
    } else {
        out->arm_m = d->torque_arm_m;
        out->sliding_radius_m = d->torque_arm_m;
        out->piston_area_m2 = 0.0;
    }
}

/// The engine map, owned by the model (the body is engine_body).
static int compile_engine(const dct_engine_def *src, dct_engine_def *out)
{
    *out = *src;
    out->body = NULL;
    out->speed_axis_rpm = copy_doubles(src->speed_axis_rpm, src->speed_axis_count);
    out->map = calloc(src->map_count ? src->map_count : 1, sizeof *out->map);
    if (!out->speed_axis_rpm || !out->map) {
        return -1;
    }
    for (unsigned r = 0; r < src->map_count; ++r) {
        out->map[r] = src->map[r];
        out->map[r].torque_nm = copy_doubles(src->map[r].torque_nm, src->map[r].torque_count);
        if (!out->map[r].torque_nm) {
            return -1;
        }
    }
    return 0;
}

/// The friction models, owned by the model (names and stages: the runs resolve them by name).
static int compile_frictions(const dct_problem *p, dct_model *m)
{
    m->frictions = calloc(p->friction_count ? p->friction_count : 1, sizeof *m->frictions);
    if (!m->frictions) {
        return -1;
    }
    m->friction_count = (int)p->friction_count;
    for (unsigned f = 0; f < p->friction_count; ++f) {
        const dct_friction_def *src = &p->frictions[f];
        dct_friction_def *out = &m->frictions[f];
        *out = *src;
        out->name = copy_text(src->name);
        out->stages = calloc(src->stage_count ? src->stage_count : 1, sizeof *out->stages);
        if (!out->name || !out->stages) {
            out->stage_count = 0;
            return -1;
        }
        for (unsigned k = 0; k < src->stage_count; ++k) {
            out->stages[k] = src->stages[k];
            out->stages[k].name = copy_text(src->stages[k].name);
            if (!out->stages[k].name) {
                return -1;
            }
        }
    }
    return 0;
}

static void compile_vehicle(const dct_vehicle_def *v, dct_model_vehicle *out)
{
    out->mass_kg = v->mass_kg;
    out->wheel_radius_m = v->wheel_radius_m;
    out->drag_coefficient = v->drag_coefficient;
    out->frontal_area_m2 = v->frontal_area_m2;
    out->air_density_kg_m3 = v->air_density_kg_m3;
    out->rolling_resistance_coefficient = v->rolling_resistance_coefficient;
    out->road_grade_rad = v->road_grade_rad;
    out->cos_grade = cos(v->road_grade_rad);
    out->sin_grade = sin(v->road_grade_rad);
    out->gravity_m_s2 = v->gravity_m_s2;
    out->speed_reading_gain = v->speed_reading_gain;
}

static void compile_shift(const dct_problem *p, dct_model_shift *out)
{
    const dct_shift_def *sh = p->shift;
    out->present = true;
    out->throttle = sh->throttle;
    out->upshift_speed_mps =
        dct_interp1(sh->schedule_throttle, sh->schedule_speed_kmh, sh->schedule_throttle_count, sh->throttle) / 3.6;
    out->holding_pressure_bar = sh->holding_pressure_bar;
    out->off_going_step_margin = sh->off_going_step_margin;
    out->off_going_release_rate_bar_per_s = sh->off_going_release_rate_bar_per_s;
    out->fill_pressure_bar = sh->fill_pressure_bar;
    out->fill_time_s = sh->fill_time_s;
    out->fill_pulse_time_s = sh->fill_pulse_time_s;
    out->off_going_release_delay_s = sh->off_going_release_delay_s;
    out->off_going_step = sh->off_going_step;
    out->rise_rate_bar_per_s = sh->rise_rate_bar_per_s;
    out->max_pressure_bar = sh->max_pressure_bar;
    out->settle_time_s = sh->settle_time_s;
    out->post_shift_time_s = sh->post_shift_time_s;
    out->max_shift_time_s = sh->max_shift_time_s;
    out->longest_run_s = dct_problem_longest_run_s(p);
    out->control = sh->control;
    out->tie_up_margin = sh->tie_up_margin;
    out->slip_control = sh->slip_control;
    out->sync_band_radps = sh->sync_band_rpm * DCT_PI / 30.0;
    out->sync_dwell_s = sh->sync_dwell_s;
}

/// A unit separator stands for the explanation: what comes before and after it is the key's
/// location and value as dct_problem_key_message writes them.
#define KEY_NOTE_MARK "\x1f"

static int compile_note(const dct_problem *p, const char *path, const char *shown, dct_model_key_note *out)
{
    char text[1024];
    dct_problem_key_message(p, path, shown, text, sizeof text, "%s", KEY_NOTE_MARK);
    char *mark = strrchr(text, KEY_NOTE_MARK[0]);
    const char *after = "";
    if (mark) {
        *mark = '\0';
        after = mark + 1;
    }
    out->before = copy_text(text);
    out->after = copy_text(after);
    return out->before && out->after ? 0 : -1;
}

void dct_model_key_message(const dct_model_key_note *note, const char *what, char *out, size_t out_size)
{
    // Through a buffer of the loader's message size, so a long message is cut where the loader cuts it.
    char text[1024];
    snprintf(text, sizeof text, "%s%s%s", note->before ? note->before : "", what, note->after ? note->after : "");
    snprintf(out, out_size, "%s", text);
}

/// Everything besides the elements that a run reads: engine, vehicle, torque sources,
/// frictions, the shift controller's parameters, solver and initial-state settings, and the
/// notes of the keys a run may blame.
static int compile_settings(const dct_problem *p, dct_model *m)
{
    m->solver = p->solver;
    m->initial = p->initial;
    m->metrics = p->metrics;
    m->plant_effects = p->effects; // the problem's effects section: part of the plant of every run
    m->recording = p->recording;
    if (p->engine && compile_engine(p->engine, &m->engine) != 0) {
        return -1;
    }
    if (p->vehicle) {
        compile_vehicle(p->vehicle, &m->vehicle);
    }
    m->sources = calloc(p->torque_source_count ? p->torque_source_count : 1, sizeof *m->sources);
    if (!m->sources) {
        return -1;
    }
    m->source_count = (int)p->torque_source_count;
    for (unsigned k = 0; k < p->torque_source_count; ++k) {
        copy_name(m->sources[k].name, p->torque_sources[k].name);
        m->sources[k].body = find_body(p, p->torque_sources[k].body);
        m->sources[k].signal = p->torque_sources[k].signal;
    }
    if (compile_frictions(p, m) != 0) {
        return -1;
    }
    if (p->shift) {
        compile_shift(p, &m->shift);
    }
    char shown[48];
    snprintf(shown, sizeof shown, "%g (default)", p->shift ? p->shift->settle_time_s : 0.0);
    if (compile_note(p, "shift.settle_time_s", shown, &m->settle_time_note) != 0 ||
        compile_note(p, "shift.holding_pressure_bar", NULL, &m->holding_pressure_note) != 0) {
        return -1;
    }
    return 0;
}

/// The shift command fires when the vehicle speed rises through the upshift speed, so in
/// the old gear at the shift throttle the engine must out-pull the road load there. A fault
/// of the file, named in the loader's form: the grade when it alone outweighs the drive,
/// else the throttle.
static bool reaches_upshift(const dct_problem *p, const dct_model *m, char *err, size_t err_size)
{
    double v_up = m->shift.upshift_speed_mps;
    double w_wheel = v_up / p->vehicle->wheel_radius_m, w_engine = w_wheel * m->old_gear_ratio;
    double drive = dct_engine_map_torque(p->engine, m->shift.throttle, w_engine * 30.0 / DCT_PI) * m->old_gear_ratio;
    double road = dct_model_road_torque(&m->vehicle, w_wheel);
    if (drive > road) {
        return true;
    }
    const dct_vehicle_def *v = p->vehicle;
    double grade = v->mass_kg * v->gravity_m_s2 * sin(v->road_grade_rad) * v->wheel_radius_m;
    bool blame_grade = grade > 0.0 && grade >= drive;
    dct_problem_key_message(p, blame_grade ? "vehicle.road_grade_rad" : "shift.throttle", NULL, err, err_size,
                            "%s: at the upshift speed %.4g km/h the engine drives the wheels with %.4g N m at "
                            "throttle %.4g but the road load is %.4g N m (%.4g N m of it the grade), so the vehicle "
                            "never reaches the upshift and the shift command never comes",
                            blame_grade ? "a grade the vehicle can climb" : "a throttle that accelerates the vehicle",
                            v_up * 3.6, drive, m->shift.throttle, road, grade);
    return false;
}

/// dct_model_create at the given shift throttle (NAN = the problem's shift.throttle).
static dct_model *create_at_throttle(const dct_problem *p, double throttle, char *err, size_t err_size)
{
    char dummy[8];
    if (!err) {
        err = dummy;
        err_size = sizeof dummy;
    }
    err[0] = '\0';
    // The loader enforces these counts; guards for problems built by hand.
    if (p->body_count > DCT_MAX_BODIES || p->mesh_count > DCT_PROBLEM_MAX_MESHES ||
        p->clutch_count > DCT_MAX_CLUTCHES) {
        dct_problem_key_message(p,
                                p->body_count > DCT_MAX_BODIES           ? "bodies"
                                : p->mesh_count > DCT_PROBLEM_MAX_MESHES ? "meshes"
                                                                         : "clutches",
                                NULL, err, err_size, "at most %d bodies, %d meshes and %d clutches", DCT_MAX_BODIES,
                                DCT_PROBLEM_MAX_MESHES, DCT_MAX_CLUTCHES);
        return NULL;
    }
    dct_model *m = calloc(1, sizeof *m);
    if (!m) {
        snprintf(err, err_size, "out of memory");
        return NULL;
    }
    m->body_count = (int)p->body_count;
    m->shaft_count = (int)p->shaft_count;
    m->clutch_count = (int)p->clutch_count;
    m->mesh_count = (int)p->mesh_count;
    m->bodies = calloc(p->body_count ? p->body_count : 1, sizeof *m->bodies);
    m->shafts = calloc(p->shaft_count ? p->shaft_count : 1, sizeof *m->shafts);
    m->clutches = calloc(p->clutch_count ? p->clutch_count : 1, sizeof *m->clutches);
    m->meshes = calloc(p->mesh_count ? p->mesh_count : 1, sizeof *m->meshes);
    if (!m->bodies || !m->shafts || !m->clutches || !m->meshes) {
        snprintf(err, err_size, "out of memory");
        dct_model_destroy(m);
        return NULL;
    }
    if (compile_settings(p, m) != 0) {
        snprintf(err, err_size, "out of memory");
        dct_model_destroy(m);
        return NULL;
    }
    if (!isnan(throttle)) {
        // Another torque level of the same shift (a calibration map's torque axis): the
        // schedule gives the upshift speed at that throttle.
        const dct_shift_def *sh = p->shift;
        m->shift.throttle = throttle;
        m->shift.upshift_speed_mps =
            dct_interp1(sh->schedule_throttle, sh->schedule_speed_kmh, sh->schedule_throttle_count, throttle) / 3.6;
    }
    for (unsigned i = 0; i < p->body_count; ++i) {
        const dct_body_def *b = &p->bodies[i];
        copy_name(m->bodies[i].name, b->name);
        m->bodies[i].inertia_kgm2 = b->inertia_kgm2;
        m->bodies[i].mass_kg = b->mass_kg;
        m->bodies[i].bearing_stiffness_n_per_m = b->bearing_stiffness_n_per_m;
        m->bodies[i].bearing_damping_ns_per_m = b->bearing_damping_ns_per_m;
        m->bodies[i].initial_speed_radps = b->initial_speed_radps;
    }
    m->vehicle_body = p->vehicle ? find_body(p, p->vehicle->body) : -1;
    if (m->vehicle_body >= 0) {
        // The car's translational mass rides on the wheel body (docs/model.md, eq. 38).
        double r = p->vehicle->wheel_radius_m;
        m->bodies[m->vehicle_body].inertia_kgm2 += p->vehicle->mass_kg * r * r;
    }
    for (unsigned i = 0; i < p->shaft_count; ++i) {
        const dct_shaft_def *s = &p->shafts[i];
        copy_name(m->shafts[i].name, s->name);
        m->shafts[i].a = find_body(p, s->from);
        m->shafts[i].b = find_body(p, s->to);
        m->shafts[i].stiffness_nm_per_rad = s->stiffness_nm_per_rad;
        m->shafts[i].damping_nms_per_rad = s->damping_nms_per_rad;
    }
    for (unsigned i = 0; i < p->clutch_count; ++i) {
        compile_clutch(p, &p->clutches[i], &m->clutches[i]);
    }
    for (unsigned i = 0; i < p->mesh_count; ++i) {
        if (compile_mesh(p, i, m, &m->meshes[i], err, err_size) != 0) {
            dct_model_destroy(m);
            return NULL;
        }
    }
    m->engine_body = p->engine ? find_body(p, p->engine->body) : -1;
    m->off_going_clutch = p->shift ? dct_problem_clutch_index(p, p->shift->off_going_clutch) : -1;
    m->on_coming_clutch = p->shift ? dct_problem_clutch_index(p, p->shift->on_coming_clutch) : -1;
    m->old_gear_ratio = NAN;
    m->new_gear_ratio = NAN;
    if (m->engine_body >= 0 && m->vehicle_body >= 0 && m->off_going_clutch >= 0) {
        double ratio[DCT_MAX_BODIES];
        unsigned old_mask = 1u << m->off_going_clutch, new_mask = 1u << m->on_coming_clutch;
        dct_model_kinematic_ratios(m, old_mask, m->vehicle_body, ratio);
        m->old_gear_ratio = ratio[m->engine_body];
        dct_model_kinematic_ratios(m, new_mask, m->vehicle_body, ratio);
        m->new_gear_ratio = ratio[m->engine_body];
        if (!isfinite(m->old_gear_ratio) || !isfinite(m->new_gear_ratio)) {
            bool old_ok = isfinite(m->old_gear_ratio);
            dct_problem_key_message(p, old_ok ? "shift.on_coming_clutch" : "shift.off_going_clutch", NULL, err,
                                    err_size,
                                    "a clutch that, locked, connects engine body '%s' to vehicle body '%s' "
                                    "(check shafts and meshes)",
                                    m->bodies[m->engine_body].name, m->bodies[m->vehicle_body].name);
            dct_model_destroy(m);
            return NULL;
        }
        if (!reaches_upshift(p, m, err, err_size)) {
            dct_model_destroy(m);
            return NULL;
        }
    }
    return m;
}

void dct_model_kinematic_ratios(const dct_model *m, unsigned locked_mask, int reference, double *ratio)
{
    // Breadth-first search over rigid kinematic links: shafts (1:1), meshes (w_b r_b = w_a r_a),
    // locked clutches (1:1). Bodies not reached get NAN.
    for (int i = 0; i < m->body_count; ++i) {
        ratio[i] = NAN;
    }
    int queue[DCT_MAX_BODIES], head = 0, tail = 0;
    ratio[reference] = 1.0;
    queue[tail++] = reference;
    while (head < tail) {
        int u = queue[head++];
        for (int s = 0; s < m->shaft_count; ++s) {
            const dct_model_shaft *sh = &m->shafts[s];
            int v = sh->a == u ? sh->b : sh->b == u ? sh->a : -1;
            if (v >= 0 && isnan(ratio[v])) {
                ratio[v] = ratio[u];
                queue[tail++] = v;
            }
        }
        for (int c = 0; c < m->clutch_count; ++c) {
            if (!(locked_mask & (1u << c))) {
                continue;
            }
            const dct_model_clutch *cl = &m->clutches[c];
            int v = cl->a == u ? cl->b : cl->b == u ? cl->a : -1;
            if (v >= 0 && isnan(ratio[v])) {
                ratio[v] = ratio[u];
                queue[tail++] = v;
            }
        }
        for (int g = 0; g < m->mesh_count; ++g) {
            const dct_model_mesh *me = &m->meshes[g];
            int v = -1;
            double r = 0.0;
            if (me->a == u) {
                v = me->b;
                r = ratio[u] * me->radius_a_m / me->radius_b_m;
            } else if (me->b == u) {
                v = me->a;
                r = ratio[u] * me->radius_b_m / me->radius_a_m;
            }
            if (v >= 0 && isnan(ratio[v])) {
                ratio[v] = r;
                queue[tail++] = v;
            }
        }
    }
}

int dct_model_clutch_by_name(const dct_model *m, const char *name, int fallback)
{
    for (int c = 0; c < m->clutch_count; ++c) {
        if (strcmp(m->clutches[c].name, name) == 0) {
            return c;
        }
    }
    return fallback;
}

int dct_model_output_body(const dct_model *m)
{
    int best = m->vehicle_body, best_n = 1;
    for (int b = 0; b < m->body_count; ++b) {
        int n = 0;
        for (int g = 0; g < m->mesh_count; ++g) {
            n += m->meshes[g].b == b;
        }
        if (n > best_n) {
            best = b;
            best_n = n;
        }
    }
    return best;
}

int dct_model_output_shaft_body(const dct_model *m)
{
    int out = dct_model_output_body(m);
    for (int g = 0; g < m->mesh_count; ++g) {
        if (m->meshes[g].b == out) return m->meshes[g].a;
    }
    return out;
}

dct_model *dct_model_create(const dct_problem *p, char *err, size_t err_size)
{
    return create_at_throttle(p, NAN, err, err_size);
}

dct_model *dct_model_create_at_throttle(const dct_problem *p, double throttle, char *err, size_t err_size)
{
    if (!p->shift || !(throttle >= 0.0 && throttle <= 1.0)) {
        if (err && err_size) {
            snprintf(err, err_size, "%s", p->shift ? "a throttle in [0, 1]" : "the problem has no shift");
        }
        return NULL;
    }
    return create_at_throttle(p, throttle, err, err_size);
}

double dct_model_shift_input_torque_nm(const dct_model *m, const dct_problem *p)
{
    if (!m->shift.present || !p->vehicle || !p->engine || !isfinite(m->old_gear_ratio)) {
        return NAN;
    }
    double w_engine = m->shift.upshift_speed_mps / p->vehicle->wheel_radius_m * m->old_gear_ratio;
    return dct_engine_map_torque(p->engine, m->shift.throttle, w_engine * 30.0 / DCT_PI);
}

dct_status dct_model_run_effects(const dct_model *m, const dct_effects *run, dct_effects *out, char *err,
                                 size_t err_size)
{
    static const dct_effects none = {0};
    *out = dct_effects_overlay(&m->plant_effects, run ? run : &none);
    return dct_effects_check(out, err, err_size);
}
