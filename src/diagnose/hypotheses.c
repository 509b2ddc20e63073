// SPDX-License-Identifier: MIT
/// Hypotheses of the diagnosis (docs/diagnose.md "Which"): the nuisance parameters are fitted
/// first (Gauss-Newton on the residual vector, finite-difference Jacobian, box bounds); every
/// candidate effect is then simulated on a grid of its parameters at that nuisance point, and
/// the nuisance is re-fitted with it through the Jacobian (a linearised joint fit). Each
/// hypothesis is cross-validated over the shifts: per fold the effect's grid point and a linear
/// nuisance correction are chosen on the training shifts only, and the held-out shift is
/// re-simulated with them (the nuisance point they start from is fitted on every shift:
/// docs/diagnose.md says what that shares).
#include "diagnose/hypotheses.h"

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dctcal/interp.h"

#define LOW_RATE_HZ 200.0 ///< the low-passed residual is kept at this rate (its band ends at 30 Hz)
#define ENVELOPE_S  0.04  ///< window of the phase-free band envelopes (firing order, high band)
#define WARM_UP_S   0.02  ///< the residual starts this long after the first sample (the filters' start)
#define FD_STEP     0.15  ///< finite-difference step in normalised nuisance units
/// A linearised step (an effect's nuisance correction, a fold's) moves no parameter further than
/// this: the Jacobian is a secant over FD_STEP, and two training shifts leave directions so flat
/// that an unbounded step runs far outside where the linear model was measured.
#define TRUST_STEP   (2.0 * FD_STEP)
#define DELAY_STEP_S 0.002 ///< sensor_delay grid: 2 ms ...
#define DELAY_POINTS 20    ///< ... to 40 ms
#define MAX_GRID     (DCT_DIAG_CHANNELS * DELAY_POINTS)

/// A measured shift prepared once: its noise, the residual layout, the measured envelopes.
typedef struct shift_data {
    const dct_measured *m;
    channels meas;
    double noise[DCT_DIAG_CHANNELS];
    double fs;
    size_t i0, dec, n_low, win, n_win, len;
    double *env_meas[2][5];
} shift_data;

typedef struct ctx {
    const dct_model *model;
    dct_problem *problem;
    const dct_diag_def *def;
    shift_data *sd;
    size_t ns;
    double nominal_damping;
    const struct job *base; ///< the nuisance-only runs at the fitted point (set once fitted)
    unsigned simulations;
    pthread_mutex_t count_lock;
    const char *stage; ///< the life stage every shift is replayed at (NULL = each sidecar's)
} ctx;

/// One simulation: a shift at a nuisance point with effects; its residual (and channels).
typedef struct job {
    size_t shift;
    double u[DIAG_NUISANCE_COUNT];
    dct_effects fx;
    int delay_ch; ///< a sensor delay applied in the residual (-1: none)
    double delay_s;
    bool keep; ///< keep the simulated channels in ch
    bool skip; ///< not run (ok stays false)
    channels ch;
    double *r; ///< sd[shift].len values, owned
    bool ok;
} job;

/* ---- residual ---- */

static double window_rms(const double *x, size_t from, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; ++i) s += x[from + i] * x[from + i];
    return n ? sqrt(s / (double)n) : 0.0;
}

static bool shift_prepare(const dct_measured *m, shift_data *sd)
{
    memset(sd, 0, sizeof *sd);
    sd->m = m;
    diag_measured_channels(m, &sd->meas);
    size_t n = m->sample_count;
    sd->fs = (double)(n - 1) / (m->time_s[n - 1] - m->time_s[0]);
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) sd->noise[k] = diag_noise_estimate(&sd->meas, k, m->shift_command_s);
    // From the start: the approach to the shift pins the engine torque, the road load and the mass.
    while (sd->i0 + 1 < n && m->time_s[sd->i0] < m->time_s[0] + WARM_UP_S) ++sd->i0;
    sd->dec = (size_t)fmax(1.0, round(sd->fs / LOW_RATE_HZ));
    sd->n_low = (n - sd->i0 + sd->dec - 1) / sd->dec;
    sd->win = (size_t)fmax(4.0, round(ENVELOPE_S * sd->fs));
    sd->n_win = (n - sd->i0) / sd->win;
    sd->len = DCT_DIAG_CHANNELS * sd->n_low + 10 * sd->n_win;
    double *band = malloc(n * sizeof(double));
    if (!band) return false;
    for (int b = 0; b < 2; ++b) {
        for (int k = 0; k < 5; ++k) {
            sd->env_meas[b][k] = malloc((sd->n_win + 1) * sizeof(double));
            if (!sd->env_meas[b][k]) {
                free(band);
                return false;
            }
            diag_band_filter(b + 1, sd->meas.v[k], band, n, sd->fs);
            for (size_t w = 0; w < sd->n_win; ++w)
                sd->env_meas[b][k][w] = window_rms(band, sd->i0 + w * sd->win, sd->win);
        }
    }
    free(band);
    return true;
}

static void shift_release(shift_data *sd)
{
    for (int b = 0; b < 2; ++b)
        for (int k = 0; k < 5; ++k) free(sd->env_meas[b][k]);
}

/// The residual vector of a simulation against the measurement, in units of each channel's
/// noise: the low-passed (30 Hz) difference of the six channels at LOW_RATE_HZ, then the
/// phase-free envelope differences in the firing and high bands of the five speed channels.
/// The vehicle-speed reading is scaled by `gain`; channel `delay_ch` (-1: none) lags by delay_s.
static bool residual(const shift_data *sd, const channels *sim, double gain, int delay_ch, double delay_s, double *out)
{
    size_t n = sd->meas.n;
    double *s = malloc(n * sizeof(double)), *d = malloc(n * sizeof(double)), *f = malloc(n * sizeof(double));
    bool ok = s && d && f;
    for (int k = 0; ok && k < DCT_DIAG_CHANNELS; ++k) {
        for (size_t i = 0; i < n; ++i) {
            double v = k == delay_ch ? dct_interp1(sim->t, sim->v[k], n, sim->t[i] - delay_s) : sim->v[k][i];
            s[i] = k == 5 ? gain * v : v;
            d[i] = s[i] - sd->meas.v[k][i];
        }
        diag_lowpass2(d, f, n, sd->fs, fmin(30.0, 0.2 * sd->fs));
        for (size_t j = 0; j < sd->n_low; ++j) out[(size_t)k * sd->n_low + j] = f[sd->i0 + j * sd->dec] / sd->noise[k];
        if (k == 5) break;
        for (int b = 0; b < 2; ++b) {
            diag_band_filter(b + 1, s, f, n, sd->fs);
            double *o = out + DCT_DIAG_CHANNELS * sd->n_low + ((size_t)b * 5 + (size_t)k) * sd->n_win;
            for (size_t w = 0; w < sd->n_win; ++w)
                o[w] = (window_rms(f, sd->i0 + w * sd->win, sd->win) - sd->env_meas[b][k][w]) / sd->noise[k];
        }
    }
    free(s);
    free(d);
    free(f);
    return ok;
}

static double sumsq(const double *r, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; ++i) s += r[i] * r[i];
    return s;
}

/* ---- simulations, in parallel ---- */

static void run_job(ctx *c, job *j)
{
    if (j->skip) return;
    char err[512];
    const shift_data *sd = &c->sd[j->shift];
    dct_model *own = NULL;
    if (c->problem && diag_nuisance_needs_model(j->u)) {
        own = diag_nuisance_model(c->problem, c->model, j->u, err, sizeof err);
    }
    const dct_model *model = own ? own : c->model;
    diag_run_adjust adj;
    diag_nuisance_adjust(j->u, c->nominal_damping, &adj);
    adj.vehicle_speed_gain = 1.0; // applied in the residual, so a kept simulation serves any gain
    adj.stage = c->stage;
    j->r = malloc(sd->len * sizeof(double));
    j->ok = j->r && (!c->problem || !diag_nuisance_needs_model(j->u) || own) &&
            diag_simulate_channels(model, sd->m, &j->fx, c->def->fidelity, &adj, &j->ch, err, sizeof err) == DCT_OK;
    dct_model_destroy(own);
    if (j->ok) {
        double gain = diag_nuisance_factor(DIAG_NU_VEHICLE_SPEED_GAIN, j->u[DIAG_NU_VEHICLE_SPEED_GAIN]);
        j->ok = residual(sd, &j->ch, gain, j->delay_ch, j->delay_s, j->r);
        if (!j->keep) diag_channels_free(&j->ch);
    }
    pthread_mutex_lock(&c->count_lock);
    ++c->simulations;
    pthread_mutex_unlock(&c->count_lock);
}

typedef struct pool {
    ctx *c;
    job *jobs;
    size_t count, next;
    pthread_mutex_t lock;
} pool;

static void *worker(void *arg)
{
    pool *p = arg;
    for (;;) {
        pthread_mutex_lock(&p->lock);
        size_t k = p->next < p->count ? p->next++ : p->count;
        pthread_mutex_unlock(&p->lock);
        if (k >= p->count) return NULL;
        run_job(p->c, &p->jobs[k]);
    }
}

static void run_jobs(ctx *c, job *jobs, size_t n)
{
    pool p = {c, jobs, n, 0, PTHREAD_MUTEX_INITIALIZER};
    unsigned nt = c->def->threads ? c->def->threads : 1, started = 0;
    pthread_t th[8];
    for (unsigned i = 0; i < nt && i < 8 && i < n; ++i) {
        if (pthread_create(&th[i], NULL, worker, &p) == 0) ++started;
    }
    if (started == 0) worker(&p);
    for (unsigned i = 0; i < started; ++i) pthread_join(th[i], NULL);
}

static void job_free(job *j)
{
    free(j->r);
    j->r = NULL;
    if (j->ch.t) diag_channels_free(&j->ch);
}

/// What a nuisance fit holds fixed besides the nuisance: an effect, or a sensor delay.
typedef struct fit_with {
    dct_effects fx;
    int delay_ch; ///< -1: none
    double delay_s;
} fit_with;

static void job_set(job *j, size_t shift, const double *u, const fit_with *w)
{
    memset(j, 0, sizeof *j);
    j->shift = shift;
    memcpy(j->u, u, sizeof j->u);
    j->fx = w->fx;
    j->delay_ch = w->delay_ch;
    j->delay_s = w->delay_s;
}

/// Summed squares of the nuisance-only runs at the fitted point, every shift.
static double base_sumsq(const ctx *c)
{
    double o = 0.0;
    for (size_t s = 0; c->base && s < c->ns; ++s) o += sumsq(c->base[s].r, c->sd[s].len);
    return o;
}

/* ---- box-bounded linear least squares on the nuisance ---- */

/// Solves min sum over the used shifts |r_s + J_s du|^2 (+ lambda diag) for du, with u0 + du
/// inside [-bound, bound] and every |du| <= radius: parameters that would leave that box are held
/// at its edge and the rest re-solved. Returns the objective of the linear model at du.
static double solve_step_within(ctx *c, double *const *r, double *const *J, const bool *use, const double *u0,
                                double lambda, double bound, double radius, double *du)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    double A[P][P] = {{0}}, g[P] = {0};
    for (size_t s = 0; s < c->ns; ++s) {
        if (!use[s]) continue;
        size_t len = c->sd[s].len;
        for (int a = 0; a < P; ++a) {
            const double *ja = J[s] + (size_t)a * len;
            for (size_t i = 0; i < len; ++i) g[a] += ja[i] * r[s][i];
            for (int b = a; b < P; ++b) {
                const double *jb = J[s] + (size_t)b * len;
                double v = 0.0;
                for (size_t i = 0; i < len; ++i) v += ja[i] * jb[i];
                A[a][b] += v;
            }
        }
    }
    for (int a = 0; a < P; ++a)
        for (int b = 0; b < a; ++b) A[a][b] = A[b][a];
    bool fixed[P] = {false};
    for (int p = 0; p < P; ++p) du[p] = 0.0;
    for (int round = 0; round <= P; ++round) {
        // Gaussian elimination on the free parameters, fixed ones moved to the right side.
        double M[P][P + 1];
        int idx[P] = {0}, nf = 0;
        for (int a = 0; a < P; ++a)
            if (!fixed[a]) idx[nf++] = a;
        for (int i = 0; i < nf; ++i) {
            int a = idx[i];
            double rhs = -g[a];
            for (int b = 0; b < P; ++b)
                if (fixed[b]) rhs -= A[a][b] * du[b];
            for (int j = 0; j < nf; ++j) M[i][j] = A[a][idx[j]];
            M[i][i] += lambda * A[a][a] + 1e-9 * (A[a][a] + 1.0);
            M[i][nf] = rhs;
        }
        for (int i = 0; i < nf; ++i) {
            int piv = i;
            for (int k = i + 1; k < nf; ++k)
                if (fabs(M[k][i]) > fabs(M[piv][i])) piv = k;
            for (int j = 0; j <= nf; ++j) {
                double t = M[i][j];
                M[i][j] = M[piv][j];
                M[piv][j] = t;
            }
            if (M[i][i] == 0.0) continue;
            for (int k = i + 1; k < nf; ++k) {
                double q = M[k][i] / M[i][i];
                for (int j = i; j <= nf; ++j) M[k][j] -= q * M[i][j];
            }
        }
        for (int i = nf - 1; i >= 0; --i) {
            double v = M[i][nf];
            for (int j = i + 1; j < nf; ++j) v -= M[i][j] * du[idx[j]];
            du[idx[i]] = M[i][i] != 0.0 ? v / M[i][i] : 0.0;
        }
        bool clipped = false;
        for (int i = 0; i < nf; ++i) {
            int a = idx[i];
            double hi = fmin(bound, u0[a] + radius), lo = fmax(-bound, u0[a] - radius);
            if (u0[a] + du[a] > hi || u0[a] + du[a] < lo) {
                du[a] = (u0[a] + du[a] > hi ? hi : lo) - u0[a];
                fixed[a] = true;
                clipped = true;
            }
        }
        if (!clipped) break;
    }
    double obj = 0.0;
    for (size_t s = 0; s < c->ns; ++s) {
        if (!use[s]) continue;
        size_t len = c->sd[s].len;
        for (size_t i = 0; i < len; ++i) {
            double v = r[s][i];
            for (int p = 0; p < P; ++p) v += J[s][(size_t)p * len + i] * du[p];
            obj += v * v;
        }
    }
    return obj;
}

static double solve_step_in(ctx *c, double *const *r, double *const *J, const bool *use, const double *u0,
                            double lambda, double bound, double *du)
{
    return solve_step_within(c, r, J, use, u0, lambda, bound, INFINITY, du);
}

static double solve_step(ctx *c, double *const *r, double *const *J, const bool *use, const double *u0, double lambda,
                         double *du)
{
    return solve_step_in(c, r, J, use, u0, lambda, 1.0, du);
}

/* ---- the nuisance-only fit ---- */

/// Runs the shifts at u (channels kept) into base[]; false when one fails.
static bool run_base(ctx *c, const fit_with *w, const double *u, job *base)
{
    for (size_t s = 0; s < c->ns; ++s) {
        job_set(&base[s], s, u, w);
        base[s].keep = true;
    }
    run_jobs(c, base, c->ns);
    for (size_t s = 0; s < c->ns; ++s)
        if (!base[s].ok) return false;
    return true;
}

static double base_objective(const ctx *c, const job *base)
{
    double o = 0.0;
    for (size_t s = 0; s < c->ns; ++s) o += sumsq(base[s].r, c->sd[s].len);
    return o;
}

/// The Jacobian of every shift's residual at base[] (point u) by forward differences; the
/// vehicle-speed gain's column from the kept channels, without a simulation.
static bool jacobian(ctx *c, const fit_with *w, const double *u, const job *base, double **J)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    job *jobs = calloc(c->ns * P, sizeof *jobs);
    if (!jobs) return false;
    size_t nj = 0;
    double h[P];
    for (int p = 0; p < P; ++p) h[p] = u[p] + FD_STEP > 1.0 ? -FD_STEP : FD_STEP;
    for (size_t s = 0; s < c->ns; ++s) {
        for (int p = 0; p < P; ++p) {
            if (p == DIAG_NU_VEHICLE_SPEED_GAIN) continue;
            job *j = &jobs[nj++];
            job_set(j, s, u, w);
            j->u[p] += h[p];
        }
    }
    run_jobs(c, jobs, nj);
    bool ok = true;
    size_t k = 0;
    for (size_t s = 0; s < c->ns; ++s) {
        size_t len = c->sd[s].len;
        for (int p = 0; p < P; ++p) {
            double *col = J[s] + (size_t)p * len;
            if (p == DIAG_NU_VEHICLE_SPEED_GAIN) {
                double gain = diag_nuisance_factor(p, u[p] + h[p]);
                ok = ok && residual(&c->sd[s], &base[s].ch, gain, w->delay_ch, w->delay_s, col);
            } else {
                const job *j = &jobs[k++];
                if (!j->ok) {
                    memset(col, 0, len * sizeof(double)); // a failed run: this direction is not used
                    continue;
                }
                memcpy(col, j->r, len * sizeof(double));
            }
            for (size_t i = 0; i < len; ++i) col[i] = (col[i] - base[s].r[i]) / h[p];
        }
    }
    for (size_t i = 0; i < nj; ++i) job_free(&jobs[i]);
    free(jobs);
    return ok;
}

/// Gauss-Newton with Levenberg-Marquardt damping on every shift, from u (base[]: its runs,
/// channels kept), for at most `iterations`. On return u is the fitted point, base[] its runs
/// and J the Jacobian of the last linearisation (computed at least once).
static dct_status gn_fit(ctx *c, const fit_with *w, double *u, job *base, double **J, int iterations)
{
    bool *all = malloc(c->ns * sizeof(bool));
    double **r = malloc(c->ns * sizeof(double *));
    job *trial = calloc(c->ns, sizeof *trial);
    if (!all || !r || !trial) {
        free(all);
        free(r);
        free(trial);
        return DCT_ERR_NOMEM;
    }
    for (size_t s = 0; s < c->ns; ++s) all[s] = true;
    double obj = base_objective(c, base), lambda = 1e-3;
    bool have_jacobian = false;
    for (int it = 0; it < iterations || !have_jacobian; ++it) {
        if (!jacobian(c, w, u, base, J)) break;
        have_jacobian = true;
        if (it >= iterations) break;
        bool improved = false;
        for (int attempt = 0; attempt < 2 && !improved; ++attempt) {
            for (size_t s = 0; s < c->ns; ++s) r[s] = base[s].r;
            double du[DIAG_NUISANCE_COUNT], un[DIAG_NUISANCE_COUNT];
            solve_step(c, r, J, all, u, lambda, du);
            for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) un[p] = u[p] + du[p];
            bool ran = run_base(c, w, un, trial);
            double o = ran ? base_objective(c, trial) : INFINITY;
            if (o < obj) {
                improved = true;
                for (size_t s = 0; s < c->ns; ++s) {
                    job_free(&base[s]);
                    base[s] = trial[s];
                }
                memcpy(u, un, sizeof un);
                double gain = (obj - o) / obj;
                obj = o;
                lambda = fmax(lambda / 3.0, 1e-6);
                if (gain < 1e-3) it = iterations; // converged
            } else {
                for (size_t s = 0; s < c->ns; ++s) job_free(&trial[s]);
                lambda *= 10.0;
            }
        }
        if (!improved) break;
    }
    free(all);
    free(r);
    free(trial);
    return DCT_OK;
}

static const fit_with nothing = {{0}, -1, 0.0};

/// The start of a nuisance fit: the better (least squares) of the nominal point and a coarse
/// look over the friction law's shape from it. The shape is where a model
/// departs most and least linearly (a steeper, slower-fading fall can turn a smooth lock-up into
/// a growing oscillation), so Gauss-Newton starts in the right basin. On return base[] holds
/// the runs at u; false when even the nominal point does not replay.
static bool coarse_start(ctx *c, const fit_with *w, double *u, job *base)
{
    for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) u[p] = 0.0;
    if (!run_base(c, w, u, base)) return false;
    double obj = base_objective(c, base);
    job *trial = calloc(c->ns, sizeof *trial);
    if (!trial) return true;
    for (int g = 1; g < 9; ++g) {
        double un[DIAG_NUISANCE_COUNT];
        for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) un[p] = 0.0;
        un[DIAG_NU_FRICTION_DROP] = 0.5 * (double)(g % 3);
        un[DIAG_NU_FRICTION_DECAY] = 0.5 * (double)(g / 3);
        bool ran = run_base(c, w, un, trial);
        double o = ran ? base_objective(c, trial) : INFINITY;
        if (o < obj) {
            for (size_t s = 0; s < c->ns; ++s) {
                job_free(&base[s]);
                base[s] = trial[s];
            }
            memcpy(u, un, sizeof un);
            obj = o;
        } else {
            for (size_t s = 0; s < c->ns; ++s) job_free(&trial[s]);
        }
    }
    free(trial);
    return true;
}

/// The nuisance-only fit: the nominal runs (their gap is the nominal gap), the coarse start,
/// then Gauss-Newton (`fit_evaluations` per shift).
static dct_status fit_nuisance(ctx *c, double *u, job *base, double **J, double *nominal_gap, char *err,
                               size_t err_size)
{
    for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) u[p] = 0.0;
    if (!run_base(c, &nothing, u, base)) {
        snprintf(err, err_size, "a measured shift does not replay through the nominal model");
        return DCT_ERR_VALUE;
    }
    double total_len = 0.0;
    for (size_t s = 0; s < c->ns; ++s) total_len += (double)c->sd[s].len;
    *nominal_gap = sqrt(base_objective(c, base) / total_len);
    for (size_t s = 0; s < c->ns; ++s) job_free(&base[s]);
    if (!coarse_start(c, &nothing, u, base)) {
        snprintf(err, err_size, "a measured shift does not replay through the nominal model");
        return DCT_ERR_VALUE;
    }
    // Each iteration costs one simulation per simulated parameter and one for the step, per shift.
    return gn_fit(c, &nothing, u, base, J, (int)(c->def->fit_evaluations / DIAG_NUISANCE_COUNT));
}

/* ---- hypotheses on a grid, cross-validated ---- */

void diag_hypothesis_effects(const diag_hypothesis *h, dct_effects *fx)
{
    memset(fx, 0, sizeof *fx);
    if (!h->effect) return;
    char spec[64], e2[128];
    snprintf(spec, sizeof spec, "%s", h->effect->name);
    dct_effects_apply_spec(spec, fx, NULL, e2, sizeof e2); // companions (e.g. thermal conductance)
    for (unsigned p = 0; p < h->param_count; ++p) dct_effect_set(h->effect, p, h->params[p], fx);
}

/// Grid point g of an effect with k parameters, normalised in [0, 1]: 5 levels for one
/// parameter, 3 per parameter for more. Returns the number of points.
static size_t effect_grid(unsigned k, size_t g, double *unorm)
{
    static const double five[5] = {0.1, 0.3, 0.5, 0.7, 0.9}, three[3] = {0.15, 0.5, 0.85};
    if (k == 1) {
        unorm[0] = five[g % 5];
        return 5;
    }
    size_t count = 1;
    for (unsigned p = 0; p < k; ++p) {
        unorm[p] = three[(g / count) % 3];
        count *= 3;
    }
    return count;
}

static void effect_values(const dct_effect_info *e, const double *unorm, double *values)
{
    for (unsigned p = 0; p < e->param_count; ++p)
        values[p] = e->params[p].min + unorm[p] * (e->params[p].max - e->params[p].min);
}

/// One hypothesis being scored: its grid of residuals at the nuisance point.
typedef struct grid {
    diag_hypothesis *h;
    size_t points;
    double **r; ///< [point * ns + shift]
    double values[MAX_GRID][DCT_EFFECT_MAX_PARAMS];
    int delay_ch[MAX_GRID];
    double trust; ///< largest |du| of a linearised nuisance step (0: unbounded)
} grid;

static void grid_free(grid *g, size_t ns)
{
    for (size_t i = 0; g->r && i < g->points * ns; ++i) free(g->r[i]);
    free(g->r);
    g->r = NULL;
}

/// The residuals of every grid point of hypothesis h at nuisance u (base[]: u's own runs).
static bool grid_build(ctx *c, grid *g, const double *u, const job *base)
{
    diag_hypothesis *h = g->h;
    size_t ns = c->ns;
    if (strcmp(h->name, "none") == 0) {
        g->points = 1;
    } else if (!h->effect) { // sensor_delay
        g->points = MAX_GRID;
    } else {
        double un[DCT_EFFECT_MAX_PARAMS];
        g->points = effect_grid(h->param_count, 0, un);
    }
    g->r = calloc(g->points * ns, sizeof(double *));
    if (!g->r) return false;
    if (h->effect) {
        job *jobs = calloc(g->points * ns, sizeof *jobs);
        if (!jobs) return false;
        for (size_t p = 0; p < g->points; ++p) {
            double un[DCT_EFFECT_MAX_PARAMS];
            effect_grid(h->param_count, p, un);
            effect_values(h->effect, un, g->values[p]);
            g->delay_ch[p] = -1;
            diag_hypothesis tmp = *h;
            memcpy(tmp.params, g->values[p], sizeof tmp.params);
            for (size_t s = 0; s < ns; ++s) {
                job *j = &jobs[p * ns + s];
                j->shift = s;
                j->delay_ch = -1;
                memcpy(j->u, u, sizeof j->u);
                diag_hypothesis_effects(&tmp, &j->fx);
            }
        }
        run_jobs(c, jobs, g->points * ns);
        for (size_t i = 0; i < g->points * ns; ++i) {
            // A grid point whose run fails is kept out of the fits.
            g->r[i] = jobs[i].ok ? jobs[i].r : NULL;
            if (!jobs[i].ok) free(jobs[i].r);
        }
        free(jobs);
        return true;
    }
    double gain = diag_nuisance_factor(DIAG_NU_VEHICLE_SPEED_GAIN, u[DIAG_NU_VEHICLE_SPEED_GAIN]);
    for (size_t p = 0; p < g->points; ++p) {
        g->delay_ch[p] = strcmp(h->name, "none") == 0 ? -1 : (int)(p / DELAY_POINTS);
        g->values[p][0] = strcmp(h->name, "none") == 0 ? 0.0 : DELAY_STEP_S * (double)(p % DELAY_POINTS + 1);
        for (size_t s = 0; s < ns; ++s) {
            g->r[p * ns + s] = malloc(c->sd[s].len * sizeof(double));
            if (!g->r[p * ns + s] ||
                !residual(&c->sd[s], &base[s].ch, gain, g->delay_ch[p], g->values[p][0], g->r[p * ns + s]))
                return false;
        }
    }
    return true;
}

/// The grid point and nuisance step that fit the used shifts best (linearised nuisance).
static size_t grid_choose(ctx *c, const grid *g, double **J, const bool *use, const double *u, double *du_out,
                          double *obj_out)
{
    size_t best = SIZE_MAX;
    double best_obj = INFINITY;
    double **r = malloc(c->ns * sizeof(double *));
    for (size_t p = 0; r && p < g->points; ++p) {
        bool have = true;
        for (size_t s = 0; s < c->ns; ++s) {
            r[s] = g->r[p * c->ns + s];
            have = have && (!use[s] || r[s]);
        }
        if (!have) continue;
        double du[DIAG_NUISANCE_COUNT];
        double o = solve_step_within(c, r, J, use, u, 0.0, 1.0, g->trust > 0.0 ? g->trust : INFINITY, du);
        if (o < best_obj) {
            best_obj = o;
            best = p;
            memcpy(du_out, du, sizeof du);
        }
    }
    free(r);
    *obj_out = best_obj;
    return best;
}

/// The hypotheses offered: none, every candidate effect of the library the replay can miss
/// (an effect acting through the engine torque is in a recording that reports the torque),
/// and a per-channel sensor time offset.
static size_t hypothesis_list(dct_measured *const *shifts, diag_hypothesis *list)
{
    size_t n = 0;
    memset(&list[n], 0, sizeof list[n]);
    snprintf(list[n++].name, sizeof list[0].name, "none");
    for (size_t e = 0; e < dct_effect_count() && n + 1 < DCT_DIAG_MAX_CANDIDATES; ++e) {
        const dct_effect_info *ei = dct_effect_at(e);
        bool in_recording = ei->acts_through_engine_torque && shifts[0]->engine_torque_nm;
        if (!ei->candidate || in_recording) continue;
        memset(&list[n], 0, sizeof list[n]);
        snprintf(list[n].name, sizeof list[n].name, "%s", ei->name);
        list[n].effect = ei;
        list[n++].param_count = ei->param_count;
    }
    memset(&list[n], 0, sizeof list[n]);
    snprintf(list[n].name, sizeof list[n].name, "sensor_delay");
    list[n++].param_count = 1;
    return n;
}

unsigned diag_hypotheses_steps(const dct_diag_def *def, dct_measured *const *shifts)
{
    (void)def;
    diag_hypothesis list[DCT_DIAG_MAX_CANDIDATES];
    return (unsigned)hypothesis_list(shifts, list) + 2;
}

/// Per hypothesis: the all-shift fit, and per fold the training fit and the held-out run.
typedef struct fold_plan {
    size_t point[DCT_DIAG_MAX_FOLDS];
    double u[DCT_DIAG_MAX_FOLDS][DIAG_NUISANCE_COUNT];
} fold_plan;

static void plan_hypothesis(ctx *c, grid *g, double **J, const double *u, size_t folds, fold_plan *plan,
                            double total_len)
{
    diag_hypothesis *h = g->h;
    bool *use = malloc(c->ns * sizeof(bool));
    if (!use) return;
    double du[DIAG_NUISANCE_COUNT] = {0}, obj;
    for (size_t s = 0; s < c->ns; ++s) use[s] = true;
    size_t p = grid_choose(c, g, J, use, u, du, &obj);
    h->train_gap = p == SIZE_MAX ? INFINITY : sqrt(obj / total_len);
    if (p != SIZE_MAX) {
        // none on every shift is the Gauss-Newton point itself (simulated, not a linear step).
        bool none = strcmp(h->name, "none") == 0;
        if (none) h->train_gap = sqrt(base_sumsq(c) / total_len);
        for (int k = 0; k < DIAG_NUISANCE_COUNT; ++k) h->u[k] = u[k] + (none ? 0.0 : du[k]);
        memcpy(h->params, g->values[p], sizeof h->params);
        h->delay_channel = g->delay_ch[p];
    }
    for (size_t f = 0; f < folds; ++f) {
        double len = 0.0;
        for (size_t s = 0; s < c->ns; ++s) {
            use[s] = c->ns == 1 || s % folds != f;
            len += use[s] ? (double)c->sd[s].len : 0.0;
        }
        memset(du, 0, sizeof du);
        plan->point[f] = grid_choose(c, g, J, use, u, du, &obj);
        h->fold_train_gap[f] = plan->point[f] == SIZE_MAX || len == 0.0 ? INFINITY : sqrt(obj / len);
        for (int k = 0; k < DIAG_NUISANCE_COUNT; ++k) plan->u[f][k] = u[k] + du[k];
    }
    free(use);
}

/// The effect's grid point that fits every shift best at the nominal plant (u = 0), without a
/// nuisance correction, and its objective in *obj; SIZE_MAX (obj infinite) when none replays.
/// Runs the grid at u = 0.
static size_t nominal_choice(ctx *c, const grid *g, double *obj)
{
    grid at0 = {g->h, 0, NULL, {{0}}, {0}, 0.0};
    double u0[DIAG_NUISANCE_COUNT] = {0};
    size_t best = SIZE_MAX;
    *obj = INFINITY;
    if (grid_build(c, &at0, u0, c->base)) {
        for (size_t p = 0; p < at0.points; ++p) {
            double o = 0.0;
            for (size_t s = 0; s < c->ns && isfinite(o); ++s)
                o = at0.r[p * c->ns + s] ? o + sumsq(at0.r[p * c->ns + s], c->sd[s].len) : INFINITY;
            if (o < *obj) {
                *obj = o;
                best = p;
            }
        }
    }
    grid_free(&at0, c->ns);
    return best;
}

/// Scratch for a second nuisance fit: two sets of every shift's runs and a Jacobian.
typedef struct refit_scratch {
    job *a, *b;
    double **J;
} refit_scratch;

static void scratch_free(const ctx *c, refit_scratch *w)
{
    for (size_t s = 0; s < c->ns; ++s) {
        if (w->a) job_free(&w->a[s]);
        if (w->b) job_free(&w->b[s]);
        if (w->J) free(w->J[s]);
    }
    free(w->a);
    free(w->b);
    free(w->J);
}

/// False when out of memory (what was allocated is freed by scratch_free).
static bool scratch_alloc(const ctx *c, refit_scratch *w)
{
    w->a = calloc(c->ns, sizeof *w->a);
    w->b = calloc(c->ns, sizeof *w->b);
    w->J = calloc(c->ns, sizeof *w->J);
    bool ok = w->a && w->b && w->J;
    for (size_t s = 0; ok && s < c->ns; ++s) {
        w->J[s] = malloc(c->sd[s].len * DIAG_NUISANCE_COUNT * sizeof(double));
        ok = w->J[s] != NULL;
    }
    return ok;
}

/// The joint fit of an effect where the effect, not the nuisance, explains what it can. The
/// linearised joint fit starts from the nuisance-only point, which may have bent to absorb what
/// it could of an effect (a kiss-point offset read as a higher friction level and a flatter
/// fall); from there the effect's best grid point may be "no effect", and the linear nuisance
/// correction cannot undo the bend. So the nuisance is fitted again with grid point p0 (the best
/// at the nominal plant, where nothing has absorbed the effect) switched on: Gauss-Newton with
/// the nuisance-only fit's budget from the better of the nominal plant and the nuisance-only
/// point; then the grid is simulated again at the re-fitted point (u_refit) and the hypothesis
/// re-planned with its own Jacobian and a bounded step. The held-out test judges it as before.
/// Returns false only when out of memory; a re-fit that cannot replay, or whose all-shift fit
/// (train_gap) ends worse than the linearised plan's, keeps the linearised plan (not refitted).
static bool refit_hypothesis(ctx *c, grid *g, size_t p0, const double *u, size_t folds, fold_plan *plan,
                             double total_len, double *u_refit)
{
    diag_hypothesis *h = g->h;
    diag_hypothesis at_p0 = *h;
    memcpy(at_p0.params, g->values[p0], sizeof at_p0.params);
    fit_with w = {{0}, -1, 0.0};
    diag_hypothesis_effects(&at_p0, &w.fx);
    double uh[DIAG_NUISANCE_COUNT] = {0};
    refit_scratch sc = {0};
    bool ok = scratch_alloc(c, &sc);
    job *base = sc.a, *at_none = sc.b;
    double **J = sc.J;
    // Two starts, the better kept: the nominal plant, where nothing has absorbed the effect, and
    // the nuisance-only point, where everything else is already fitted.
    bool started = ok && run_base(c, &w, uh, base);
    if (ok && run_base(c, &w, u, at_none) && (!started || base_objective(c, at_none) < base_objective(c, base))) {
        for (size_t s = 0; s < c->ns; ++s) {
            job_free(&base[s]);
            base[s] = at_none[s];
            memset(&at_none[s], 0, sizeof at_none[s]);
        }
        memcpy(uh, u, sizeof uh);
        started = true;
    }
    // The nuisance-only fit's Gauss-Newton budget (fit_nuisance).
    int iterations = (int)(c->def->fit_evaluations / DIAG_NUISANCE_COUNT);
    if (started && gn_fit(c, &w, uh, base, J, iterations) == DCT_OK) {
        grid fresh = {h, 0, NULL, {{0}}, {0}, TRUST_STEP};
        if (grid_build(c, &fresh, uh, base)) {
            diag_hypothesis before = *h;
            fold_plan plan_before = *plan;
            grid old = *g;
            *g = fresh;
            plan_hypothesis(c, g, J, uh, folds, plan, total_len);
            if (h->train_gap <= before.train_gap) {
                grid_free(&old, c->ns);
                memcpy(u_refit, uh, sizeof uh);
                h->refitted = true;
            } else {
                grid_free(g, c->ns);
                *g = old;
                *h = before;
                *plan = plan_before;
            }
        } else {
            grid_free(&fresh, c->ns);
            ok = false;
        }
    }
    scratch_free(c, &sc);
    return ok;
}

/// Correlation length (in values) of a residual block: 1 + 2 sum of its autocorrelation up to
/// its first non-positive lag, so that block length / it counts the independent values.
static double correlation_length(const double *x, size_t n)
{
    double mean = 0.0, var = 0.0;
    for (size_t i = 0; i < n; ++i) mean += x[i] / (double)n;
    for (size_t i = 0; i < n; ++i) var += (x[i] - mean) * (x[i] - mean);
    if (!(var > 0.0) || n < 8) return 1.0;
    double tau = 1.0;
    for (size_t lag = 1; lag < n / 4; ++lag) {
        double c = 0.0;
        for (size_t i = 0; i + lag < n; ++i) c += (x[i] - mean) * (x[i + lag] - mean);
        double rho = c / var;
        if (rho <= 0.0) break;
        tau += 2.0 * rho;
    }
    return tau;
}

/// Where block b of a shift's residual starts and how long it is.
static void block_span(const shift_data *sd, int b, size_t *from, size_t *n)
{
    if (b < DCT_DIAG_CHANNELS) {
        *from = (size_t)b * sd->n_low;
        *n = sd->n_low;
    } else {
        *from = DCT_DIAG_CHANNELS * sd->n_low + (size_t)(b - DCT_DIAG_CHANNELS) * sd->n_win;
        *n = sd->n_win;
    }
}

const char *diag_block_name(int b, char *buf, size_t size)
{
    static const char *const ch[DCT_DIAG_CHANNELS] = {"engine_speed_rpm",       "drum_speed_rpm",
                                                      "odd_hub_speed_rpm",      "even_hub_speed_rpm",
                                                      "output_shaft_speed_rpm", "vehicle_speed_kmh"};
    if (b < DCT_DIAG_CHANNELS)
        snprintf(buf, size, "%s low-passed", ch[b]);
    else
        snprintf(buf, size, "%s %s envelope", ch[(b - DCT_DIAG_CHANNELS) % 5],
                 (b - DCT_DIAG_CHANNELS) / 5 == 0 ? "firing" : "high-band");
    return buf;
}

/// Effective independent values of a shift's residual: each block (a channel's low-passed
/// residual, an envelope) counts its length over its correlation length.
static double effective_count(const shift_data *sd, const double *r)
{
    double neff = 0.0;
    for (int k = 0; k < DCT_DIAG_CHANNELS; ++k) {
        const double *b = r + (size_t)k * sd->n_low;
        neff += (double)sd->n_low / correlation_length(b, sd->n_low);
    }
    for (int e = 0; e < 10; ++e) {
        const double *b = r + DCT_DIAG_CHANNELS * sd->n_low + (size_t)e * sd->n_win;
        neff += (double)sd->n_win / correlation_length(b, sd->n_win);
    }
    return neff;
}

/// Runs every hypothesis's held-out shifts with what its folds chose and pools the gaps.
static bool cross_validate(ctx *c, grid *grids, size_t nh, const fold_plan *plans, size_t folds, diag_hypotheses *out)
{
    size_t per = c->ns == 1 ? 1 : c->ns, nj = nh * per;
    job *jobs = calloc(nj, sizeof *jobs);
    size_t *fold_of = calloc(nj, sizeof *fold_of);
    if (!jobs || !fold_of) {
        free(jobs);
        free(fold_of);
        return false;
    }
    for (size_t h = 0; h < nh; ++h) {
        for (size_t s = 0; s < per; ++s) {
            size_t f = c->ns == 1 ? 0 : s % folds, p = plans[h].point[f];
            job *j = &jobs[h * per + s];
            fold_of[h * per + s] = f;
            j->shift = s;
            j->delay_ch = -1;
            memcpy(j->u, plans[h].u[f], sizeof j->u);
            j->keep = grids[h].delay_ch[p == SIZE_MAX ? 0 : p] >= 0;
            if (p == SIZE_MAX) {
                j->skip = true; // no grid point could be fitted: nothing to predict with
                continue;
            }
            diag_hypothesis tmp = *grids[h].h;
            memcpy(tmp.params, grids[h].values[p], sizeof tmp.params);
            diag_hypothesis_effects(&tmp, &j->fx);
        }
    }
    run_jobs(c, jobs, nj);
    for (size_t h = 0; h < nh; ++h) {
        double sq[DCT_DIAG_MAX_FOLDS] = {0}, len[DCT_DIAG_MAX_FOLDS] = {0}, all_sq = 0.0, all_len = 0.0;
        bool failed = false;
        for (size_t s = 0; s < per; ++s) {
            job *j = &jobs[h * per + s];
            size_t f = fold_of[h * per + s], p = plans[h].point[f];
            const shift_data *sd = &c->sd[s];
            if (p == SIZE_MAX || !j->ok) {
                failed = true;
                continue;
            }
            if (grids[h].delay_ch[p] >= 0) {
                double gain = diag_nuisance_factor(DIAG_NU_VEHICLE_SPEED_GAIN, j->u[DIAG_NU_VEHICLE_SPEED_GAIN]);
                residual(sd, &j->ch, gain, grids[h].delay_ch[p], grids[h].values[p][0], j->r);
            }
            double q = sumsq(j->r, sd->len);
            if (h == 0) out->fold_neff[f] += effective_count(sd, j->r);
            for (int b = 0; b < DIAG_BLOCKS; ++b) {
                size_t from, nb;
                block_span(sd, b, &from, &nb);
                grids[h].h->fold_block_ss[f][b] += sumsq(j->r + from, nb);
                grids[h].h->fold_block_n[f][b] += (double)nb;
                if (h == 0) out->fold_block_neff[f][b] += (double)nb / correlation_length(j->r + from, nb);
            }
            sq[f] += q;
            len[f] += (double)sd->len;
            all_sq += q;
            all_len += (double)sd->len;
        }
        diag_hypothesis *hy = grids[h].h;
        for (size_t f = 0; f < folds; ++f) hy->fold_gap[f] = len[f] > 0 ? sqrt(sq[f] / len[f]) : INFINITY;
        hy->heldout_gap = failed || all_len == 0 ? INFINITY : sqrt(all_sq / all_len);
    }
    for (size_t i = 0; i < nj; ++i) job_free(&jobs[i]);
    free(jobs);
    free(fold_of);
    return true;
}

/// The gap white recorder noise alone leaves: each low-passed channel keeps the share of the
/// noise power the filter passes (the sum of its impulse response squared); the envelopes,
/// windowed RMS values, are taken as noise-free.
static double noise_gap(const ctx *c)
{
    double num = 0.0, den = 0.0;
    for (size_t s = 0; s < c->ns; ++s) {
        const shift_data *sd = &c->sd[s];
        size_t n = 4096;
        double *x = calloc(n, sizeof(double)), *y = malloc(n * sizeof(double));
        if (!x || !y) {
            free(x);
            free(y);
            return 0.0;
        }
        x[0] = 1.0;
        diag_lowpass2(x, y, n, sd->fs, fmin(30.0, 0.2 * sd->fs));
        double pass = sumsq(y, n);
        free(x);
        free(y);
        num += pass * (double)(DCT_DIAG_CHANNELS * sd->n_low);
        den += (double)sd->len;
    }
    return den > 0 ? sqrt(num / den) : 0.0;
}

/// The strain of the nuisance-only fit: the parameters it holds at a bound, and the likelihood
/// ratio (with the residual's effective count) of the linearised fit with every bound widened
/// to the square of its factor against the bounded one: how much the data want a plant outside
/// its documented ranges.
static void nuisance_strain(ctx *c, const double *u, const job *base, double **J, diag_hypotheses *out)
{
    double **r = malloc(c->ns * sizeof(double *));
    bool *all = malloc(c->ns * sizeof(bool));
    if (!r || !all) {
        free(r);
        free(all);
        return;
    }
    double neff = 0.0;
    for (size_t s = 0; s < c->ns; ++s) {
        r[s] = base[s].r;
        all[s] = true;
        neff += effective_count(&c->sd[s], base[s].r);
    }
    out->at_bound = 0;
    for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) out->at_bound += fabs(u[p]) >= 0.999;
    double du[DIAG_NUISANCE_COUNT];
    double bounded = solve_step_in(c, r, J, all, u, 0.0, 1.0, du);
    double relaxed = solve_step_in(c, r, J, all, u, 0.0, 2.0, du);
    out->strain_evidence = out->at_bound && relaxed > 0.0 ? neff * log(bounded / relaxed) : 0.0;
    free(r);
    free(all);
}

/// The effects re-fitted when the nuisance-only point is bent: the def->refit_effects whose best
/// grid point fits every shift best at the nominal plant (a re-fit costs about 65 replays per shift;
/// docs/diagnose.md "Re-fitted joint fit"). Those compete on equal terms: each is re-fitted whether or not
/// its linearised choice already was that point.
static bool refit_best(ctx *c, grid *grids, fold_plan *plans, double (*refit_u)[DIAG_NUISANCE_COUNT], const double *u,
                       double total_len, diag_hypotheses *out)
{
    size_t p0[DCT_DIAG_MAX_CANDIDATES];
    double obj[DCT_DIAG_MAX_CANDIDATES];
    for (size_t h = 0; h < out->count; ++h) {
        const diag_hypothesis *hy = &out->list[h];
        p0[h] = SIZE_MAX;
        obj[h] = INFINITY;
        if (!hy->effect) continue;
        p0[h] = nominal_choice(c, &grids[h], &obj[h]);
    }
    for (unsigned n = 0; n < c->def->refit_effects; ++n) {
        size_t pick = SIZE_MAX;
        for (size_t h = 0; h < out->count; ++h)
            if (isfinite(obj[h]) && (pick == SIZE_MAX || obj[h] < obj[pick])) pick = h;
        if (pick == SIZE_MAX) break;
        obj[pick] = INFINITY;
        if (!refit_hypothesis(c, &grids[pick], p0[pick], u, out->folds, &plans[pick], total_len, refit_u[pick]))
            return false;
    }
    return true;
}

/// A re-fit can find a nuisance basin that the nuisance-only fit missed, and an effect must not
/// be named for the basin alone: `none` is offered every re-fitted point with the effect off.
/// When the best of them fits every shift better than none's own point, none is fitted again
/// from there (Gauss-Newton, the nuisance-only fit's budget); when that ends better, none,
/// sensor_delay and the strain test move to the new point (u, base[], J). The effects keep their
/// own fits. Returns false only when out of memory.
static bool offer_basins(ctx *c, grid *grids, fold_plan *plans, double (*refit_u)[DIAG_NUISANCE_COUNT], double *u,
                         job *base, double **J, double total_len, diag_hypotheses *out)
{
    size_t ns = c->ns;
    refit_scratch sc = {0};
    bool ok = scratch_alloc(c, &sc);
    job *trial = sc.a, *start = sc.b;
    double **Jn = sc.J;
    double own = base_objective(c, base), best = own, un[DIAG_NUISANCE_COUNT];
    bool found = false;
    for (size_t h = 0; ok && h < out->count; ++h) {
        if (!out->list[h].refitted) continue;
        double o = run_base(c, &nothing, refit_u[h], trial) ? base_objective(c, trial) : INFINITY;
        for (size_t s = 0; s < ns; ++s) {
            if (o < best) {
                job_free(&start[s]);
                start[s] = trial[s];
                memset(&trial[s], 0, sizeof trial[s]);
            } else {
                job_free(&trial[s]);
            }
        }
        if (o < best) {
            best = o;
            memcpy(un, refit_u[h], sizeof un);
            found = true;
        }
    }
    if (ok && found &&
        gn_fit(c, &nothing, un, start, Jn, (int)(c->def->fit_evaluations / DIAG_NUISANCE_COUNT)) == DCT_OK &&
        base_objective(c, start) < own) {
        for (size_t s = 0; s < ns; ++s) {
            job_free(&base[s]);
            base[s] = start[s];
            memset(&start[s], 0, sizeof start[s]);
            memcpy(J[s], Jn[s], c->sd[s].len * DIAG_NUISANCE_COUNT * sizeof(double));
        }
        memcpy(u, un, sizeof un);
        nuisance_strain(c, u, base, J, out);
        out->none_moved = true;
        for (size_t h = 0; ok && h < out->count; ++h) {
            if (out->list[h].effect) continue; // none and sensor_delay are built on base[]
            grid_free(&grids[h], ns);
            ok = grid_build(c, &grids[h], u, base);
            if (ok) plan_hypothesis(c, &grids[h], J, u, out->folds, &plans[h], total_len);
        }
    }
    scratch_free(c, &sc);
    return ok;
}

dct_status diag_hypotheses_run(const dct_model *model, dct_problem *problem, dct_measured *const *shifts,
                               size_t shift_count, const dct_diag_def *def, diag_step_fn step, void *step_user,
                               diag_hypotheses *out, char *err, size_t err_size)
{
    memset(out, 0, sizeof *out);
    ctx c = {model, problem, def, NULL, shift_count, 1.0, NULL, 0, PTHREAD_MUTEX_INITIALIZER, NULL};
    c.nominal_damping = model->solver.damping_scale > 0.0 ? model->solver.damping_scale : 1.0;
    c.sd = calloc(shift_count, sizeof *c.sd);
    job *base = calloc(shift_count, sizeof *base);
    double **J = calloc(shift_count, sizeof *J);
    grid *grids = calloc(DCT_DIAG_MAX_CANDIDATES, sizeof *grids);
    fold_plan *plans = calloc(DCT_DIAG_MAX_CANDIDATES, sizeof *plans);
    dct_status st = c.sd && base && J && grids && plans ? DCT_OK : DCT_ERR_NOMEM;
    for (size_t s = 0; st == DCT_OK && s < shift_count; ++s) {
        if (!shift_prepare(shifts[s], &c.sd[s])) st = DCT_ERR_NOMEM;
        J[s] = st == DCT_OK ? malloc(c.sd[s].len * DIAG_NUISANCE_COUNT * sizeof(double)) : NULL;
        if (!J[s]) st = DCT_ERR_NOMEM;
    }
    double u[DIAG_NUISANCE_COUNT] = {0};
    double refit_u[DCT_DIAG_MAX_CANDIDATES][DIAG_NUISANCE_COUNT];
    if (st == DCT_OK) st = fit_nuisance(&c, u, base, J, &out->nominal_gap, err, err_size);
    if (st == DCT_OK) nuisance_strain(&c, u, base, J, out);
    c.base = base;
    if (st == DCT_OK && step) step(step_user, "nuisance parameters fitted");
    out->count = st == DCT_OK ? hypothesis_list(shifts, out->list) : 0;
    double total_len = 0.0;
    for (size_t s = 0; s < shift_count && c.sd; ++s) total_len += (double)c.sd[s].len;
    out->folds = shift_count == 1 ? 1 : (shift_count < DCT_DIAG_MAX_FOLDS ? shift_count : DCT_DIAG_MAX_FOLDS);
    // The nuisance-only point is bent when it holds parameters at their bounds and widening them
    // would fit significantly better (the strain test of docs/diagnose.md): then what it absorbed
    // may be an effect, and the effects' joint fits are re-fitted (refit_hypothesis).
    bool bent = st == DCT_OK && def->refit_effects > 0 && out->at_bound &&
                out->strain_evidence > diag_chi2_upper(out->at_bound, def->significance);
    for (size_t h = 0; st == DCT_OK && h < out->count; ++h) {
        grids[h].h = &out->list[h];
        if (!grid_build(&c, &grids[h], u, base)) st = DCT_ERR_NOMEM;
        if (st == DCT_OK) plan_hypothesis(&c, &grids[h], J, u, out->folds, &plans[h], total_len);
        char what[96];
        snprintf(what, sizeof what, "candidate %s fitted", out->list[h].name);
        if (st == DCT_OK && step) step(step_user, what);
    }
    if (st == DCT_OK && bent && !refit_best(&c, grids, plans, refit_u, u, total_len, out)) st = DCT_ERR_NOMEM;
    if (st == DCT_OK && bent && !offer_basins(&c, grids, plans, refit_u, u, base, J, total_len, out))
        st = DCT_ERR_NOMEM;
    if (st == DCT_OK && !cross_validate(&c, grids, out->count, plans, out->folds, out)) st = DCT_ERR_NOMEM;
    if (st == DCT_OK && step) step(step_user, "held-out shifts scored");
    if (st == DCT_OK) out->noise_gap = noise_gap(&c);
    out->simulations = c.simulations;
    if (st == DCT_ERR_NOMEM) snprintf(err, err_size, "out of memory");
    for (size_t h = 0; grids && h < DCT_DIAG_MAX_CANDIDATES; ++h) grid_free(&grids[h], shift_count);
    for (size_t s = 0; s < shift_count; ++s) {
        if (base) job_free(&base[s]);
        if (J) free(J[s]);
        if (c.sd) shift_release(&c.sd[s]);
    }
    free(grids);
    free(plans);
    free(J);
    free(base);
    free(c.sd);
    return st;
}

dct_status diag_hypothesis_channels(const dct_model *model, dct_problem *problem, const dct_measured *m,
                                    const diag_hypothesis *h, const dct_diag_def *def, channels *out, char *err,
                                    size_t err_size)
{
    dct_model *own =
        problem && diag_nuisance_needs_model(h->u) ? diag_nuisance_model(problem, model, h->u, err, err_size) : NULL;
    if (problem && diag_nuisance_needs_model(h->u) && !own) return DCT_ERR_VALUE;
    diag_run_adjust adj;
    diag_nuisance_adjust(h->u, model->solver.damping_scale > 0.0 ? model->solver.damping_scale : 1.0, &adj);
    double gain = adj.vehicle_speed_gain;
    adj.vehicle_speed_gain = 1.0; // as in the fit: the reading is scaled, the car starts at the measured speed
    dct_effects fx;
    diag_hypothesis_effects(h, &fx);
    dct_status st = diag_simulate_channels(own ? own : model, m, &fx, def->fidelity, &adj, out, err, err_size);
    dct_model_destroy(own);
    for (size_t i = 0; st == DCT_OK && i < out->n; ++i) out->v[5][i] *= gain;
    if (st == DCT_OK && h->delay_channel >= 0 && !h->effect && strcmp(h->name, "sensor_delay") == 0) {
        int k = h->delay_channel;
        double *v = malloc(out->n * sizeof(double));
        if (!v) return DCT_ERR_NOMEM;
        for (size_t i = 0; i < out->n; ++i) v[i] = dct_interp1(out->t, out->v[k], out->n, out->t[i] - h->params[0]);
        memcpy(out->v[k], v, out->n * sizeof(double));
        free(v);
    }
    return st;
}

/* ---- the friction state (dctcal identify) ---- */

/// Inverts the symmetric n x n matrix a (row stride P) in place by Gauss-Jordan with partial
/// pivoting; false when it is singular.
static bool invert(double a[DIAG_NUISANCE_COUNT][DIAG_NUISANCE_COUNT], int n)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    double inv[P][P] = {{0}};
    for (int i = 0; i < n; ++i) inv[i][i] = 1.0;
    for (int i = 0; i < n; ++i) {
        int piv = i;
        for (int k = i + 1; k < n; ++k)
            if (fabs(a[k][i]) > fabs(a[piv][i])) piv = k;
        if (!(fabs(a[piv][i]) > 0.0)) return false;
        for (int j = 0; j < n; ++j) {
            double t = a[i][j];
            a[i][j] = a[piv][j];
            a[piv][j] = t;
            t = inv[i][j];
            inv[i][j] = inv[piv][j];
            inv[piv][j] = t;
        }
        double d = a[i][i];
        for (int j = 0; j < n; ++j) {
            a[i][j] /= d;
            inv[i][j] /= d;
        }
        for (int k = 0; k < n; ++k) {
            if (k == i || a[k][i] == 0.0) continue;
            double q = a[k][i];
            for (int j = 0; j < n; ++j) {
                a[k][j] -= q * a[i][j];
                inv[k][j] -= q * inv[i][j];
            }
        }
    }
    memcpy(a, inv, sizeof inv);
    return true;
}

/// The covariance of the fitted nuisance point: s^2 (J'J)^-1 over the parameters inside their
/// bounds, s^2 the residual's variance per value and every value weighted by the number of
/// values per independent one (the residual is correlated: docs/identify.md).
/// Time (s from the residual's start) of value i of a shift's residual: the low-passed blocks
/// at LOW_RATE_HZ, the envelopes one per ENVELOPE_S window.
static double residual_time(const shift_data *sd, size_t i)
{
    size_t low = DCT_DIAG_CHANNELS * sd->n_low;
    return i < low ? (double)(i % sd->n_low) / LOW_RATE_HZ : (double)((i - low) % sd->n_win) * ENVELOPE_S;
}

/// The cluster-robust (sandwich) covariance A^-1 B A^-1 G/(G-1): the residual is cut into
/// clusters of every channel over one correlation time of one shift (the longest correlation
/// length of its low-passed blocks), and B sums the outer products of each cluster's J'r. A
/// misfit that persists over a phase then counts as one value per cluster, not one per sample
/// (docs/identify.md). Minv is (J'J)^-1 over the nf free parameters idx.
static void cluster_covariance(ctx *c, const job *base, double **J, const int *idx, int nf,
                               double Minv[DIAG_NUISANCE_COUNT][DIAG_NUISANCE_COUNT], diag_state_fit *out)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    double B[P][P] = {{0}};
    size_t clusters = 0;
    for (size_t s = 0; s < c->ns; ++s) {
        const shift_data *sd = &c->sd[s];
        double tc = ENVELOPE_S;
        for (int k = 0; k < DCT_DIAG_CHANNELS; ++k)
            tc = fmax(tc, correlation_length(base[s].r + (size_t)k * sd->n_low, sd->n_low) / LOW_RATE_HZ);
        size_t nc = (size_t)(residual_time(sd, sd->n_low - 1) / tc) + 1;
        double(*g)[P] = calloc(nc, sizeof *g);
        if (!g) return;
        for (size_t i = 0; i < sd->len; ++i) {
            size_t k = (size_t)(residual_time(sd, i) / tc);
            if (k >= nc) k = nc - 1;
            for (int a = 0; a < nf; ++a) g[k][a] += J[s][(size_t)idx[a] * sd->len + i] * base[s].r[i];
        }
        for (size_t k = 0; k < nc; ++k)
            for (int a = 0; a < nf; ++a)
                for (int b = 0; b < nf; ++b) B[a][b] += g[k][a] * g[k][b];
        clusters += nc;
        free(g);
    }
    out->clusters = clusters;
    if (clusters < 2) return;
    double corr = (double)clusters / (double)(clusters - 1), T[P][P] = {{0}};
    for (int a = 0; a < nf; ++a)
        for (int b = 0; b < nf; ++b)
            for (int k = 0; k < nf; ++k) T[a][b] += Minv[a][k] * B[k][b];
    for (int a = 0; a < nf; ++a)
        for (int b = 0; b < nf; ++b) {
            double v = 0.0;
            for (int k = 0; k < nf; ++k) v += T[a][k] * Minv[k][b];
            out->cov_cluster[idx[a]][idx[b]] = corr * v;
        }
}

static void fit_covariance(ctx *c, const double *u, const job *base, double **J, diag_state_fit *out)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    double A[P][P] = {{0}}, n = 0.0, neff = 0.0, ss = 0.0;
    for (size_t s = 0; s < c->ns; ++s) {
        size_t len = c->sd[s].len;
        for (int a = 0; a < P; ++a)
            for (int b = a; b < P; ++b) {
                double v = 0.0;
                for (size_t i = 0; i < len; ++i) v += J[s][(size_t)a * len + i] * J[s][(size_t)b * len + i];
                A[a][b] += v;
                A[b][a] = A[a][b];
            }
        n += (double)len;
        neff += effective_count(&c->sd[s], base[s].r);
        ss += sumsq(base[s].r, len);
    }
    int idx[P] = {0}, nf = 0;
    for (int p = 0; p < P; ++p) {
        out->free[p] = fabs(u[p]) < 0.999 && A[p][p] > 0.0;
        if (out->free[p]) idx[nf++] = p;
    }
    double M[P][P] = {{0}};
    for (int i = 0; i < nf; ++i)
        for (int j = 0; j < nf; ++j) M[i][j] = A[idx[i]][idx[j]];
    out->n_values = n;
    out->n_effective = neff;
    out->sumsq = ss;
    memset(out->cov, 0, sizeof out->cov);
    if (!(neff > (double)nf) || !invert(M, nf)) {
        out->cov_ok = false;
        return;
    }
    double s2 = ss / (n - (double)nf) * (n / neff);
    for (int i = 0; i < nf; ++i)
        for (int j = 0; j < nf; ++j) out->cov[idx[i]][idx[j]] = s2 * M[i][j];
    out->cov_ok = true;
    cluster_covariance(c, base, J, idx, nf, M, out);
}

/// Leave-one-fold-out linear steps from the fitted point (folds as in the cross-validation):
/// how far the point moves without each fold's shifts, the scatter of the estimate over the
/// operating points (no simulation).
static void fold_steps(ctx *c, const double *u, const job *base, double **J, diag_state_fit *out)
{
    double **r = malloc(c->ns * sizeof(double *));
    bool *use = malloc(c->ns * sizeof(bool));
    out->fold_count = c->ns < 2 ? 0 : c->ns < DCT_DIAG_MAX_FOLDS ? c->ns : DCT_DIAG_MAX_FOLDS;
    for (size_t f = 0; r && use && f < out->fold_count; ++f) {
        for (size_t s = 0; s < c->ns; ++s) {
            r[s] = base[s].r;
            use[s] = s % out->fold_count != f;
        }
        double du[DIAG_NUISANCE_COUNT];
        solve_step_in(c, r, J, use, u, 0.0, 1.0, du);
        for (int p = 0; p < DIAG_NUISANCE_COUNT; ++p) out->fold_u[f][p] = u[p] + du[p];
    }
    if (!r || !use) out->fold_count = 0;
    free(r);
    free(use);
}

/// The profile of the friction level through the linearised model: for each level on a grid
/// over its box, the least squares with every other parameter re-fitted inside its box (no
/// simulation). The interval holds the levels whose 2 log LR against the best stays below
/// chi2(1, 0.95): it follows the ridges along which other parameters compensate the level
/// (the engine torque, the inertias) until they meet their bounds.
static void level_profile(ctx *c, const double *u, const job *base, double **J, diag_state_fit *out)
{
    enum {
        P = DIAG_NUISANCE_COUNT,
        L = DIAG_NU_FRICTION_LEVEL,
        GRID = 321
    };
    double **r = calloc(c->ns, sizeof(double *)), **col = calloc(c->ns, sizeof(double *));
    bool *all = malloc(c->ns * sizeof(bool));
    bool ok = r && col && all;
    for (size_t s = 0; s < c->ns; ++s) {
        if (!ok) break;
        size_t len = c->sd[s].len;
        all[s] = true;
        r[s] = malloc(len * sizeof(double));
        col[s] = malloc(len * sizeof(double));
        ok = r[s] && col[s];
        if (ok) memcpy(col[s], J[s] + (size_t)L * len, len * sizeof(double));
        if (ok) memset(J[s] + (size_t)L * len, 0, len * sizeof(double)); // the level is held
    }
    double ss[GRID], best = INFINITY;
    for (int g = 0; ok && g < GRID; ++g) {
        double d = -1.0 + 2.0 * g / (GRID - 1) - u[L], du[P];
        for (size_t s = 0; s < c->ns; ++s) {
            size_t len = c->sd[s].len;
            for (size_t i = 0; i < len; ++i) r[s][i] = base[s].r[i] + col[s][i] * d;
        }
        ss[g] = solve_step_in(c, r, J, all, u, 0.0, 1.0, du);
        best = fmin(best, ss[g]);
    }
    // The ends: where 2 log LR crosses chi2(1, 0.95) = 3.84, linear between grid points (the
    // grid's own step, 2/320 in normalised units, is 0.1 % of mu_s at the default range).
    out->level_low = out->level_high = u[L];
    const double crit = 3.841458821, step = 2.0 / (GRID - 1);
    for (int g = 0; ok && g < GRID; ++g) {
        double lr = out->n_effective * log(ss[g] / best), level = -1.0 + step * g;
        if (lr >= crit) continue;
        double lo = level, hi = level;
        if (g > 0) {
            double prev = out->n_effective * log(ss[g - 1] / best);
            if (prev >= crit) lo = level - step * (crit - lr) / (prev - lr);
        }
        if (g + 1 < GRID) {
            double next = out->n_effective * log(ss[g + 1] / best);
            if (next >= crit) hi = level + step * (crit - lr) / (next - lr);
        }
        out->level_low = fmin(out->level_low, lo);
        out->level_high = fmax(out->level_high, hi);
    }
    out->profile_ok = ok;
    for (size_t s = 0; s < c->ns && r && col; ++s) {
        size_t len = c->sd[s].len;
        if (col[s] && r[s]) memcpy(J[s] + (size_t)L * len, col[s], len * sizeof(double));
        free(r[s]);
        free(col[s]);
    }
    free(r);
    free(col);
    free(all);
}

/// Runs the shifts at u and fits from there at c->stage; *obj its final least squares.
static dct_status fit_from(ctx *c, double *u, job *base, double **J, double *obj)
{
    *obj = INFINITY;
    if (!run_base(c, &nothing, u, base)) return DCT_OK; // this start does not replay
    dct_status st = gn_fit(c, &nothing, u, base, J, (int)(c->def->fit_evaluations / DIAG_NUISANCE_COUNT));
    if (st == DCT_OK) *obj = base_objective(c, base);
    return st;
}

dct_status diag_fit_state(const dct_model *model, dct_problem *problem, dct_measured *const *shifts, size_t shift_count,
                          const dct_diag_def *def, const char *const *stages, size_t stage_count, diag_state_fit *out,
                          char *err, size_t err_size)
{
    enum {
        P = DIAG_NUISANCE_COUNT
    };
    memset(out, 0, sizeof *out);
    ctx c = {model, problem, def, NULL, shift_count, 1.0, NULL, 0, PTHREAD_MUTEX_INITIALIZER, NULL};
    c.nominal_damping = model->solver.damping_scale > 0.0 ? model->solver.damping_scale : 1.0;
    c.sd = calloc(shift_count, sizeof *c.sd);
    job *base = calloc(shift_count, sizeof *base), *best = calloc(shift_count, sizeof *best);
    double **J = calloc(shift_count, sizeof *J);
    double(*look_u)[P] = calloc(stage_count ? stage_count : 1, sizeof *look_u);
    dct_status st = c.sd && base && best && J && look_u && stage_count <= DIAG_MAX_STAGES ? DCT_OK : DCT_ERR_NOMEM;
    for (size_t s = 0; st == DCT_OK && s < shift_count; ++s) {
        if (!shift_prepare(shifts[s], &c.sd[s])) st = DCT_ERR_NOMEM;
        J[s] = st == DCT_OK ? malloc(c.sd[s].len * P * sizeof(double)) : NULL;
        if (!J[s]) st = DCT_ERR_NOMEM;
    }
    double total_len = 0.0;
    for (size_t s = 0; st == DCT_OK && s < shift_count; ++s) total_len += (double)c.sd[s].len;
    // Progress: one step per stage look, per Gauss-Newton start (at most 2) and the intervals.
    unsigned step = 0, steps = (unsigned)stage_count + (stage_count < 2 ? (unsigned)stage_count : 2u) + 1u;
    char what[96];
    // The stage look: each stage's coarse start.
    size_t order[DIAG_MAX_STAGES];
    for (size_t k = 0; st == DCT_OK && k < stage_count; ++k) {
        c.stage = stages[k];
        order[k] = k;
        bool ran = coarse_start(&c, &nothing, look_u[k], base);
        out->stage_gap[k] = ran ? sqrt(base_objective(&c, base) / total_len) : INFINITY;
        for (size_t s = 0; s < shift_count; ++s) job_free(&base[s]);
        snprintf(what, sizeof what, "stage look at %.40s (gap %.3g)", stages[k], out->stage_gap[k]);
        if (def->progress) def->progress(def->progress_user, what, ++step, steps);
    }
    for (size_t i = 1; i < stage_count; ++i)
        for (size_t j = i; j > 0 && out->stage_gap[order[j]] < out->stage_gap[order[j - 1]]; --j) {
            size_t t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    // Gauss-Newton from the two best looks (neighbouring stages can tie: the friction level
    // trades off against the engine torque, docs/identify.md); the better fit is kept.
    double u[P] = {0}, best_obj = INFINITY;
    for (size_t i = 0; st == DCT_OK && i < stage_count && i < 2; ++i) {
        size_t k = order[i];
        if (!isfinite(out->stage_gap[k])) break;
        c.stage = stages[k];
        double uk[P], o;
        memcpy(uk, look_u[k], sizeof uk);
        st = fit_from(&c, uk, base, J, &o);
        out->start_stage[i] = k;
        out->start_gap[i] = sqrt(o / total_len);
        memcpy(out->start_u[i], uk, sizeof uk);
        out->start_count = i + 1;
        snprintf(what, sizeof what, "fit from %.40s (gap %.3g)", stages[k], out->start_gap[i]);
        if (def->progress) def->progress(def->progress_user, what, ++step, steps);
        if (st == DCT_OK && o < best_obj) {
            best_obj = o;
            out->stage_index = k;
            memcpy(u, uk, sizeof u);
            for (size_t s = 0; s < shift_count; ++s) {
                job_free(&best[s]);
                best[s] = base[s];
                memset(&base[s], 0, sizeof base[s]);
            }
        }
        for (size_t s = 0; s < shift_count; ++s) job_free(&base[s]);
    }
    if (st == DCT_OK && !isfinite(best_obj)) {
        snprintf(err, err_size, "a measured shift does not replay through the model at any life stage");
        st = DCT_ERR_VALUE;
    }
    // The covariance wants the Jacobian at the fitted point (gn_fit's is one step old).
    if (st == DCT_OK) c.stage = stages[out->stage_index];
    if (st == DCT_OK && !jacobian(&c, &nothing, u, best, J)) st = DCT_ERR_NOMEM;
    if (st == DCT_OK) {
        memcpy(out->u, u, sizeof u);
        fit_covariance(&c, u, best, J, out);
        fold_steps(&c, u, best, J, out);
        level_profile(&c, u, best, J, out);
        out->gap = sqrt(out->sumsq / total_len);
        if (def->progress) def->progress(def->progress_user, "intervals (covariance, folds, profile)", steps, steps);
    }
    out->simulations = c.simulations;
    if (st == DCT_ERR_NOMEM) snprintf(err, err_size, "out of memory");
    for (size_t s = 0; s < shift_count; ++s) {
        if (base) job_free(&base[s]);
        if (best) job_free(&best[s]);
        if (J) free(J[s]);
        if (c.sd) shift_release(&c.sd[s]);
    }
    free(look_u);
    free(J);
    free(base);
    free(best);
    free(c.sd);
    return st;
}
