// SPDX-License-Identifier: MIT
/// identify.json, identify.md and friction.png (docs/identify.md): the friction state, its
/// place on the life axis, and the friction the recordings imply against the fitted law.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/num_text.h"
#include "dctcal/friction.h"
#include "dctcal/fsutil.h"
#include "dctcal/identify.h"
#include "dctcal/plot.h"
#include "dctcal/trace.h"
#include "diagnose/json_file.h"
#include "diagnose/nuisance.h"

#define RPM_TO_RADPS    0.10471975511965977
#define SMOOTH_HALF_S   0.010 ///< the speeds are averaged over +-10 ms before differentiating ...
#define DIFF_HALF_S     0.005 ///< ... and differentiated over +-5 ms (the 3 rpm noise would dominate otherwise)
#define MIN_SLIP_RPM    30.0  ///< below this the clutch may stick: no friction coefficient is read there
#define MIN_FORCE_SHARE 0.2   ///< points at less than this share of the shift's largest clamp force are dropped
#define CURVE_POINTS    120

static json_t *interval_json(double value, double low, double high, int *ok)
{
    json_t *o = json_object();
    *ok &= dct_json_set(o, "value", dct_json_real(value, 6));
    *ok &= dct_json_set(o, "low", dct_json_real(low, 6));
    *ok &= dct_json_set(o, "high", dct_json_real(high, 6));
    return o;
}

/// An interval's `constrained` flag and the span the documented factor ranges alone allow.
static json_t *constrained_json(json_t *o, bool constrained, double span_low, double span_high, int *ok)
{
    json_t *span = json_object();
    *ok &= span != NULL;
    *ok &= dct_json_set(span, "low", dct_json_real(span_low, 6));
    *ok &= dct_json_set(span, "high", dct_json_real(span_high, 6));
    *ok &= dct_json_set(o, "documented_span", span);
    *ok &= dct_json_set(o, "constrained", json_boolean(constrained));
    return o;
}

static json_t *identify_json(const dct_identify_report *r)
{
    json_t *root = json_object(), *looks = json_object(), *nu = json_object(), *corr = json_object(),
           *held = json_array();
    int ok = root && looks && nu && corr && held;
    ok &= dct_json_set(root, "shifts", json_integer((json_int_t)r->shift_count));
    ok &= dct_json_set(root, "clutch", dct_json_text(r->clutch));
    ok &= dct_json_set(root, "friction", dct_json_text(r->friction));
    for (size_t k = 0; k < r->look_count; ++k)
        ok &= dct_json_set(looks, r->looks[k].stage,
                           isfinite(r->looks[k].gap) ? dct_json_real(r->looks[k].gap, 6) : json_null());
    ok &= dct_json_set(root, "stage_look_gap", looks);
    ok &= dct_json_set(root, "reference_stage", dct_json_text(r->reference_stage));
    ok &= dct_json_set(root, "mu_s",
                       constrained_json(interval_json(r->mu_s, r->mu_s_low, r->mu_s_high, &ok), r->mu_s_constrained,
                                        r->mu_s_span_low, r->mu_s_span_high, &ok));
    ok &= dct_json_set(
        root, "gradient_per_mps",
        constrained_json(interval_json(r->gradient_per_mps, r->gradient_low_per_mps, r->gradient_high_per_mps, &ok),
                         r->gradient_constrained, r->gradient_span_low, r->gradient_span_high, &ok));
    ok &= dct_json_set(root, "mu_at_1mps", dct_json_real(r->mu_at_1mps, 6));
    json_t *sd = json_object();
    ok &= dct_json_set(sd, "mu_s_curvature", dct_json_real(r->sd_curvature[0], 4));
    ok &= dct_json_set(sd, "mu_s_scatter", r->have_scatter ? dct_json_real(r->sd_scatter[0], 4) : json_null());
    ok &= dct_json_set(sd, "gradient_curvature", dct_json_real(r->sd_curvature[1], 4));
    ok &= dct_json_set(sd, "gradient_scatter", r->have_scatter ? dct_json_real(r->sd_scatter[1], 4) : json_null());
    ok &= dct_json_set(root, "standard_deviations", sd);
    json_t *prof = json_object();
    ok &= dct_json_set(prof, "low", dct_json_real(r->mu_s_profile_low, 6));
    ok &= dct_json_set(prof, "high", dct_json_real(r->mu_s_profile_high, 6));
    ok &= dct_json_set(root, "mu_s_profile", prof);
    json_t *alt = json_object();
    ok &= dct_json_set(alt, "stage", dct_json_text(r->alt_stage));
    ok &= dct_json_set(alt, "mu_s", dct_json_real(r->alt_mu_s, 6));
    ok &= dct_json_set(alt, "gradient_per_mps", dct_json_real(r->alt_gradient_per_mps, 6));
    ok &= dct_json_set(alt, "gap", dct_json_real(r->alt_gap, 6));
    ok &= dct_json_set(alt, "evidence_against", dct_json_real(r->alt_evidence, 6));
    ok &= dct_json_set(alt, "within_interval", json_boolean(r->alt_within));
    ok &= dct_json_set(root, "other_start", r->alt_stage[0] ? alt : json_null());
    if (!r->alt_stage[0]) json_decref(alt);
    ok &= dct_json_set(root, "life_km", interval_json(r->life_km, r->life_low_km, r->life_high_km, &ok));
    ok &= dct_json_set(root, "stage", dct_json_text(r->stage));
    ok &= dct_json_set(root, "beyond_law", dct_json_text(r->beyond > 0 ? "newer" : r->beyond < 0 ? "older" : "no"));
    ok &= dct_json_set(root, "law_gradient_per_mps", dct_json_real(r->law_gradient_per_mps, 6));
    ok &= dct_json_set(root, "gradient_agrees_with_law", json_boolean(r->gradient_agrees));
    ok &= dct_json_set(root, "given_stage", r->given_stage[0] ? dct_json_text(r->given_stage) : json_null());
    ok &= dct_json_set(root, "given_stage_agrees", r->given_agrees < 0 ? json_null() : json_boolean(r->given_agrees));
    for (int p = 0; p < DCT_DIAG_NUISANCE; ++p) {
        ok &= dct_json_set(nu, dct_diag_nuisance_name(p), dct_json_real(r->nuisance[p], 6));
        ok &= dct_json_set(corr, dct_diag_nuisance_name(p), dct_json_real(r->level_correlation[p], 4));
        if (r->at_bound[p]) ok &= json_array_append_new(held, dct_json_text(dct_diag_nuisance_name(p))) == 0;
    }
    ok &= dct_json_set(root, "nuisance", nu);
    ok &= dct_json_set(root, "held_at_bound", held);
    ok &= dct_json_set(root, "friction_level_correlation", corr);
    ok &= dct_json_set(root, "intervals", json_boolean(r->intervals));
    ok &= dct_json_set(root, "gap_after_stage_look", dct_json_real(r->gap_look, 6));
    ok &= dct_json_set(root, "gap", dct_json_real(r->gap, 6));
    ok &= dct_json_set(root, "effective_values", dct_json_real(r->n_effective, 6));
    ok &= dct_json_set(root, "simulations", json_integer(r->simulations));
    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

/// A centred moving average of x over +-h samples (shorter at the ends).
static void smooth(const double *x, double *y, size_t n, size_t h)
{
    for (size_t i = 0; i < n; ++i) {
        size_t a = i > h ? i - h : 0, b = i + h < n ? i + h : n - 1;
        double s = 0.0;
        for (size_t k = a; k <= b; ++k) s += x[k];
        y[i] = s / (double)(b - a + 1);
    }
}

/// Writes one shift's friction points "slip_rpm mu_measured replay_slip_rpm mu_replay"
/// (docs/identify.md):
/// the on-coming clutch's torque from the engine side's balance, J_e a_e + J_d a_d = T_e +
/// tau_on + tau_off (the recorded speeds; the recorded torque as the fit scales it, and the
/// off-going torque, from the fitted replay), over the fitted replay's clamp force. Returns the
/// points written.
static size_t friction_points(const dct_model *fm, const dct_measured *m, const dct_sim_result *sim, FILE *fp)
{
    int on = fm->on_coming_clutch, off = fm->off_going_clutch;
    const dct_model_clutch *c = &fm->clutches[on];
    char name[5][DCT_NAME_MAX + 24];
    snprintf(name[0], sizeof name[0], "%s_torque_nm", c->name);
    snprintf(name[1], sizeof name[1], "%s_pressure_bar", c->name);
    snprintf(name[2], sizeof name[2], "%s_torque_nm", fm->clutches[off].name);
    snprintf(name[3], sizeof name[3], "%s_slip_rpm", c->name);
    snprintf(name[4], sizeof name[4], "engine_torque_nm"); // the recorded torque as the fit scales it
    int col[5];
    for (int k = 0; k < 5; ++k) col[k] = dct_trace_column(sim->trace, name[k]);
    size_t n = m->sample_count, h = (size_t)lround(SMOOTH_HALF_S * m->sample_rate_hz),
           d = (size_t)lround(DIFF_HALF_S * m->sample_rate_hz);
    double *we = malloc(n * sizeof(double)), *wd = malloc(n * sizeof(double));
    double *force = malloc(n * sizeof(double));
    if (!we || !wd || !force || col[0] < 0 || col[1] < 0 || col[2] < 0 || col[3] < 0 || col[4] < 0 ||
        !m->engine_torque_nm || d == 0) {
        free(we);
        free(wd);
        free(force);
        return 0;
    }
    smooth(m->engine_speed_rpm, we, n, h);
    smooth(m->drum_speed_rpm, wd, n, h);
    double fmax_n = 0.0, t0 = m->time_s[0];
    for (size_t i = 0; i < n; ++i) {
        double p = dct_trace_interp(sim->trace, (size_t)col[1], m->time_s[i] - t0);
        force[i] = fmax(0.0, p - c->kiss_point_bar) * 1e5 * c->piston_area_m2;
        fmax_n = fmax(fmax_n, force[i]);
    }
    double je = fm->bodies[fm->engine_body].inertia_kgm2, jd = fm->bodies[c->a].inertia_kgm2;
    // The on-coming clutch's hub channel: the even hub when it is the even clutch.
    const double *hub = on == dct_model_clutch_by_name(fm, "even", on) ? m->even_hub_speed_rpm : m->odd_hub_speed_rpm;
    size_t written = 0;
    for (size_t i = d; i + d < n; ++i) {
        double slip = fabs(m->drum_speed_rpm[i] - hub[i]);
        if (m->time_s[i] < m->shift_command_s || slip < MIN_SLIP_RPM || force[i] < MIN_FORCE_SHARE * fmax_n) continue;
        double dt = m->time_s[i + d] - m->time_s[i - d];
        double ae = (we[i + d] - we[i - d]) * RPM_TO_RADPS / dt, ad = (wd[i + d] - wd[i - d]) * RPM_TO_RADPS / dt;
        double t_rel = m->time_s[i] - t0;
        double tau_off = dct_trace_interp(sim->trace, (size_t)col[2], t_rel);
        double tau_on = je * ae + jd * ad - dct_trace_interp(sim->trace, (size_t)col[4], t_rel) - tau_off;
        double tau_sim = dct_trace_interp(sim->trace, (size_t)col[0], t_rel);
        double slip_sim = fabs(dct_trace_interp(sim->trace, (size_t)col[3], t_rel));
        fprintf(fp, "%.3f %.6f ", slip, fabs(tau_on) / (c->arm_m * force[i]));
        if (slip_sim >= MIN_SLIP_RPM) // where the replay's clutch sticks its torque is not its friction
            fprintf(fp, "%.3f %.6f\n", slip_sim, fabs(tau_sim) / (c->arm_m * force[i]));
        else
            fprintf(fp, "NaN NaN\n"); // gnuplot draws no point
        ++written;
    }
    free(we);
    free(wd);
    free(force);
    return written;
}

/// friction.dat (points of every shift, a blank line between shifts) and curves.dat (the
/// fitted law and every stage's nominal law against slip speed).
static dct_status write_friction_data(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                                      const dct_diag_def *def, const dct_identify_report *r, const double *u,
                                      const char *dir, size_t *points_out, char *err, size_t err_size)
{
    char path[4096];
    dct_atomic_file f;
    *points_out = 0;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "friction.dat")) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    dct_model *fm = diag_nuisance_model(def->problem, model, u, err, err_size);
    dct_status st = fm ? DCT_OK : DCT_ERR_VALUE;
    size_t points = 0;
    for (size_t s = 0; fm && st == DCT_OK && s < shift_count; ++s) {
        diag_run_adjust adj;
        diag_nuisance_adjust(u, model->solver.damping_scale > 0.0 ? model->solver.damping_scale : 1.0, &adj);
        adj.stage = r->reference_stage;
        dct_sim_result *sim = dct_sim_result_create();
        st = sim ? diag_replay_run(fm, shifts[s], NULL, def->fidelity, &adj, sim, err, err_size) : DCT_ERR_NOMEM;
        if (st == DCT_OK) {
            points += friction_points(fm, shifts[s], sim, f.fp);
            fprintf(f.fp, "\n\n");
        }
        dct_sim_result_destroy(sim);
    }
    const dct_model_clutch *c = &model->clutches[model->on_coming_clutch];
    const dct_friction_def *fd = &model->frictions[c->friction];
    dct_atomic_file g;
    bool curves = dct_atomic_open(&g, dct_path_join(path, sizeof path, dir, "curves.dat")) == DCT_OK;
    for (int i = 0; curves && i <= CURVE_POINTS; ++i) {
        double slip = 600.0 * i / CURVE_POINTS, v = slip * RPM_TO_RADPS * c->sliding_radius_m;
        dct_friction_params p;
        fprintf(g.fp, "%.3f", slip);
        if (fm && dct_friction_for_stage(&fm->frictions[c->friction], r->reference_stage, &p) == DCT_OK)
            fprintf(g.fp, " %.6f", dct_friction_mu(&p, v, NULL));
        for (unsigned s = 0; s < fd->stage_count; ++s) {
            if (dct_friction_for_stage(fd, fd->stages[s].name, &p) == DCT_OK)
                fprintf(g.fp, " %.6f", dct_friction_mu(&p, v, NULL));
        }
        fprintf(g.fp, "\n");
    }
    dct_model_destroy(fm);
    if (!curves || dct_atomic_commit(&g) != DCT_OK) {
        if (st == DCT_OK) snprintf(err, err_size, "cannot write %s", path);
        if (st == DCT_OK) st = DCT_ERR_IO;
    }
    if (dct_atomic_commit(&f) != DCT_OK && st == DCT_OK) {
        snprintf(err, err_size, "cannot write %s/friction.dat", dir);
        st = DCT_ERR_IO;
    }
    *points_out = points;
    return st;
}

static dct_status write_picture(const dct_model *model, const dct_identify_report *r, size_t points, const char *dir,
                                char *err, size_t err_size)
{
    const dct_friction_def *fd = &model->frictions[model->clutches[model->on_coming_clutch].friction];
    dct_plot *p = dct_plot_create(1300, 700);
    if (!p) return DCT_ERR_NOMEM;
    char title[320];
    snprintf(title, sizeof title,
             "%s clutch: friction against slip. Identified %s, %.0f km (95 %%: %.0f-%.0f), mu_s %.4f (%.4f-%.4f)",
             r->clutch, r->stage, r->life_km, r->life_low_km, r->life_high_km, r->mu_s, r->mu_s_low, r->mu_s_high);
    dct_plot_cmd(p,
                 "set title %s noenhanced\nset xlabel 'slip speed (rpm)'\nset ylabel 'friction coefficient'\n"
                 "set key outside right top vertical Left reverse noenhanced\nset grid\nset xrange [0:600]\n"
                 "plot ",
                 dct_plot_label(p, title));
    if (points > 0) {
        dct_plot_cmd(p, "'friction.dat' u 1:2 w p pt 7 ps 0.5 lc rgb '#7f7f7f' t 'implied by the recordings',"
                        " '' u 3:4 w p pt 7 ps 0.5 lc rgb '#ff7f0e' t 'fitted replay',");
    }
    dct_plot_cmd(p, " 'curves.dat' u 1:2 w l lw 3 lc rgb '#d62728' t 'fitted law'");
    static const char *const colour[] = {"#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf"};
    for (unsigned s = 0; s < fd->stage_count; ++s) {
        char label[DCT_NAME_MAX + 16];
        snprintf(label, sizeof label, "%s (nominal)", fd->stages[s].name);
        dct_plot_cmd(p, ", '' u 1:%u w l dt 2 lw 2 lc rgb '%s' t %s", s + 3, colour[s % 6], dct_plot_label(p, label));
    }
    dct_plot_cmd(p, "\n");
    dct_status st = dct_plot_run(p, dir, "friction.png", err, err_size);
    dct_plot_destroy(p);
    return st;
}

static void write_md(FILE *fp, const dct_identify_report *r, size_t points)
{
    fprintf(fp, "# Friction state from %zu measured shift%s\n\n", r->shift_count, r->shift_count == 1 ? "" : "s");
    fprintf(fp, "On-coming clutch `%s`, friction `%s`; docs/identify.md explains every figure.\n\n", r->clutch,
            r->friction);
    fprintf(fp, "| quantity | value | 95 %% interval |\n|---|---|---|\n");
    fprintf(fp, "| static coefficient mu_s | %.4f | %.4f .. %.4f |\n", r->mu_s, r->mu_s_low, r->mu_s_high);
    fprintf(fp, "| gradient at lock-up, 1/(m/s) | %.5f | %.5f .. %.5f |\n", r->gradient_per_mps,
            r->gradient_low_per_mps, r->gradient_high_per_mps);
    fprintf(fp, "| life, km | %.0f | %.0f .. %.0f |\n\n", r->life_km, r->life_low_km, r->life_high_km);
    char scatter[64];
    if (r->have_scatter)
        snprintf(scatter, sizeof scatter, "%.5f", r->sd_scatter[0]);
    else
        snprintf(scatter, sizeof scatter, "not available (one shift)");
    fprintf(fp,
            "Standard deviation of mu_s: %.5f from the fit's curvature, %s from the scatter over the held-out "
            "folds; profile interval %.4f .. %.4f (every other factor re-fitted inside its bounds). The interval "
            "spans these and, when not rejected, the other start's optimum (docs/identify.md section 2).\n\n",
            r->sd_curvature[0], scatter, r->mu_s_profile_low, r->mu_s_profile_high);
    bool held = false;
    for (int p = DCT_DIAG_NUISANCE - 1; p >= 0; --p) {
        const char *n = dct_diag_nuisance_name(p);
        if (r->at_bound[p] && strncmp(n, "friction_", 9) == 0) {
            fprintf(fp, "%s `%s` is held at its bound", held ? "," : "**Censored:**", n);
            held = true;
        }
    }
    if (held) fprintf(fp, ": the data want a friction beyond its range, and the intervals are conditional on it.\n\n");
    fprintf(fp, "**Stage: %s**%s.", r->stage,
            r->beyond > 0   ? " (mu_s above the life law's newest value: the interval is the law's plateau)"
            : r->beyond < 0 ? " (mu_s below the life law's oldest value: the interval is the law's plateau)"
                            : "");
    if (r->given_agrees >= 0)
        fprintf(fp, " The sidecars give `%s`: the data %s with it.", r->given_stage,
                r->given_agrees ? "agree" : "do not agree");
    else
        fprintf(fp, " The sidecars give no common stage.");
    fprintf(fp, "\nThe life law's gradient there is %.5f 1/(m/s): %s the fitted gradient's interval%s.\n\n",
            r->law_gradient_per_mps, r->gradient_agrees ? "inside" : "outside",
            r->gradient_agrees ? "" : " (the friction's shape departs from the law: the life is placed by mu_s)");
    if (r->alt_stage[0])
        fprintf(fp,
                "The fit started from the second-best stage look (%s) ends at mu_s %.4f, gradient %.5f, gap %s: "
                "2 log LR %s against it, so it is %s (docs/identify.md).\n\n",
                r->alt_stage, r->alt_mu_s, r->alt_gradient_per_mps, dct_num(r->alt_gap, 3).s,
                dct_num(r->alt_evidence, 1).s, r->alt_within ? "not rejected and the intervals reach it" : "rejected");
    if (!r->intervals) fprintf(fp, "Too few independent values for a covariance: the intervals are points.\n\n");
    if (!r->mu_s_constrained || !r->gradient_constrained)
        fprintf(fp,
                "**Not constrained by the data:** the 95 %% interval of %s is at least as wide as what the "
                "friction factors' documented ranges alone allow at %s (mu_s %.4f .. %.4f, gradient %.5f .. %.5f): "
                "these shifts do not tell %s, whatever the interval's numbers say.\n\n",
                !r->mu_s_constrained && !r->gradient_constrained ? "mu_s and of the gradient"
                : !r->mu_s_constrained                           ? "mu_s"
                                                                 : "the gradient",
                r->reference_stage, r->mu_s_span_low, r->mu_s_span_high, r->gradient_span_low, r->gradient_span_high,
                !r->mu_s_constrained ? "the friction's state (nor the life)" : "the friction's shape");
    fprintf(fp, "## Stage look\n\n| stage | gap after the coarse friction look |\n|---|---|\n");
    for (size_t k = 0; k < r->look_count; ++k)
        fprintf(fp, "| %s%s | %s |\n", r->looks[k].stage,
                strcmp(r->looks[k].stage, r->reference_stage) == 0 ? " (reference)" : "",
                dct_num(r->looks[k].gap, 3).s); // "—": that stage's look replay failed
    fprintf(fp, "\nGap after the fit: %s (noise units); %.0f effective independent values; %u simulations.\n\n",
            dct_num(r->gap, 3).s, r->n_effective, r->simulations);
    fprintf(fp, "## Fitted factors and what trades off against the friction level\n\n"
                "| factor | value | correlation with friction_level |\n|---|---|---|\n");
    for (int p = 0; p < DCT_DIAG_NUISANCE; ++p)
        fprintf(fp, "| %s | %.4f%s | %+.2f |\n", dct_diag_nuisance_name(p), r->nuisance[p],
                r->at_bound[p] ? " (at bound)" : "", r->level_correlation[p]);
    fprintf(fp, "\n![friction against slip](friction.png)\n\n%zu points implied by the recordings%s.\n", points,
            points ? "" : " (none: the recordings carry no engine torque, or no slipping sample passed)");
}

const char *const dct_identify_result_names[] = {"identify.json", "identify.md", "friction.png",
                                                 "friction.dat",  "curves.dat",  NULL};

dct_status dct_identify_write(const dct_model *model, dct_measured *const *shifts, size_t shift_count,
                              const dct_diag_def *def, const dct_identify_report *r, const char *dir, char *err,
                              size_t err_size)
{
    if (dct_mkdirs(dir) != DCT_OK) {
        snprintf(err, err_size, "cannot create %s", dir);
        return DCT_ERR_IO;
    }
    char path[4096];
    dct_status st = dct_json_file_write(dct_path_join(path, sizeof path, dir, "identify.json"), identify_json(r), 6);
    if (st != DCT_OK) {
        snprintf(err, err_size, st == DCT_ERR_NOMEM ? "out of memory writing %s" : "cannot write %s", path);
        return st;
    }
    double u[DIAG_NUISANCE_COUNT];
    for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) {
        const diag_nuisance_info *ni = diag_nuisance_at(p);
        u[p] = log(r->nuisance[p]) / log(ni->max_factor);
    }
    // The picture and its data are part of the result: a failure fails the run (docs/outputs.md),
    // so no report links a stale picture.
    size_t points = 0;
    st = write_friction_data(model, shifts, shift_count, def, r, u, dir, &points, err, err_size);
    if (st == DCT_OK) st = write_picture(model, r, points, dir, err, err_size);
    if (st != DCT_OK) return st;
    dct_atomic_file f;
    if (dct_atomic_open(&f, dct_path_join(path, sizeof path, dir, "identify.md")) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    write_md(f.fp, r, points);
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "cannot write %s", path);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}
