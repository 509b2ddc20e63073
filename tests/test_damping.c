// SPDX-License-Identifier: MIT
// Design 8.9: the modal damping of the default problem, from the model's own M, K and C.
// K and C are the finite-difference Jacobian of dct_plant_eval with respect to the angles and
// the speeds (fast fidelity: mean mesh stiffness, bearings rigid; both clutches open, as in the
// inertia phase where the hub/transfer mode self-excites; teeth on their loaded flank, i.e.
// without the lash dead zone, which is the state of a power-on shift). The hub/transfer mode must
// have zeta in [0.027, 0.033]: zeta_T = 0.03 of docs/model.md within 10 %, so the problem
// file's transfer-shaft damping cannot drift silently. tools/modal_damping.py computes the
// same modes from the file.
#include <math.h>
#include <string.h>

#include "check.h"
#include "dctcal/friction.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "model/plant.h"

#define N_MAX DCT_MAX_BODIES

typedef struct modal {
    int n;
    double hz[N_MAX], zeta[N_MAX], even_hub_kinetic[N_MAX];
} modal;

/// Cyclic Jacobi on a symmetric n x n matrix: eigenvalues on the diagonal, vectors in v (columns).
static void jacobi(int n, double a[N_MAX][N_MAX], double v[N_MAX][N_MAX])
{
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            v[i][j] = i == j;
        }
    }
    for (int sweep = 0; sweep < 100; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < n; ++j) {
                *(i == j ? &diag : &off) += a[i][j] * a[i][j];
            }
        }
        if (off <= 1e-30 * diag) {
            return;
        }
        for (int p = 0; p < n; ++p) {
            for (int q = p + 1; q < n; ++q) {
                if (fabs(a[p][q]) < 1e-300) continue;
                double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                double t = copysign(1.0, theta) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; ++k) {
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; ++k) {
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; ++k) {
                    double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
        }
    }
}

/// Modes of the model with both clutches open, from the FD Jacobian of the plant.
static modal model_modes(const dct_model *m, double damping_scale)
{
    dct_plant d;
    memset(&d, 0, sizeof d);
    d.full = false;
    d.friction_mode = DCT_FRICTION_EVENTS;
    d.damping_scale = damping_scale;
    d.lash_scale = 0.0; // loaded flank
    int nb = m->body_count;
    d.n_state = 2 * nb + 1;
    d.engine_torque_index = 2 * nb;
    d.pid_index = d.intervention_lag_index = -1;
    for (int i = 0; i < DCT_MAX_BODIES; ++i) d.bearing_index[i] = -1;
    for (int c = 0; c < DCT_MAX_CLUTCHES; ++c) {
        d.actuator_index[c] = d.thermal_index[c] = -1;
        d.mode[c] = DCT_CLUTCH_FREE;
    }
    for (int c = 0; c < m->clutch_count; ++c) {
        CHECK(dct_friction_for_stage(&m->frictions[m->clutches[c].friction], "final", &d.friction[c]) == DCT_OK);
    }
    dct_plant_inputs in;
    memset(&in, 0, sizeof in);
    in.throttle = 0.4;
    double y0[2 * N_MAX + 1] = {0.0};
    for (int i = 0; i < nb; ++i) y0[2 * i + 1] = 18.0; // 20 km/h at the wheels: rolling resistance saturated
    y0[2 * nb] = 100.0;
    static dct_plant_out out;
    // A non-finite derivative is reported (1: the integrator retries with a smaller step),
    // a finite one is not: the one-pass exponent test of dct_plant_eval.
    const double non_finite[] = {NAN, INFINITY, -INFINITY};
    for (int k = 0; k < 3; ++k) {
        double y[2 * N_MAX + 1], ydot[2 * N_MAX + 1];
        memcpy(y, y0, sizeof y);
        y[2 * (nb - 1) + 1] = non_finite[k]; // the last body's speed: its angle's rate
        CHECK(dct_plant_eval(m, &d, &in, 0.0, y, ydot, &out) == 1);
        y[2 * (nb - 1) + 1] = -1e6; // large but finite everywhere
        CHECK(dct_plant_eval(m, &d, &in, 0.0, y, ydot, &out) == 0);
    }
    double kmat[N_MAX][N_MAX], cmat[N_MAX][N_MAX];
    for (int j = 0; j < nb; ++j) {
        for (int which = 0; which < 2; ++which) { // 0: angle j, 1: speed j
            double h = which == 0 ? 1e-7 : 1e-5, ap[N_MAX], am[N_MAX];
            double y[2 * N_MAX + 1], ydot[2 * N_MAX + 1];
            memcpy(y, y0, sizeof y);
            y[2 * j + which] += h;
            CHECK(dct_plant_eval(m, &d, &in, 0.0, y, ydot, &out) == 0);
            for (int i = 0; i < nb; ++i) ap[i] = ydot[2 * i + 1];
            y[2 * j + which] -= 2.0 * h;
            CHECK(dct_plant_eval(m, &d, &in, 0.0, y, ydot, &out) == 0);
            for (int i = 0; i < nb; ++i) am[i] = ydot[2 * i + 1];
            for (int i = 0; i < nb; ++i) {
                double v = -m->bodies[i].inertia_kgm2 * (ap[i] - am[i]) / (2.0 * h);
                if (which == 0)
                    kmat[i][j] = v;
                else
                    cmat[i][j] = v;
            }
        }
    }
    // Mass-normalised: A = M^-1/2 K M^-1/2 (symmetrised: FD noise only).
    double a[N_MAX][N_MAX], v[N_MAX][N_MAX];
    for (int i = 0; i < nb; ++i) {
        for (int j = 0; j < nb; ++j) {
            double kij = 0.5 * (kmat[i][j] + kmat[j][i]);
            a[i][j] = kij / sqrt(m->bodies[i].inertia_kgm2 * m->bodies[j].inertia_kgm2);
        }
    }
    jacobi(nb, a, v);
    double lam_max = 0.0;
    for (int r = 0; r < nb; ++r) lam_max = fmax(lam_max, a[r][r]);
    int even = -1;
    for (int i = 0; i < nb; ++i) {
        if (strcmp(m->bodies[i].name, "even_hub") == 0) even = i;
    }
    CHECK(even >= 0);
    modal md = {0};
    for (int r = 0; r < nb; ++r) {
        if (a[r][r] <= 1e-12 * lam_max) continue; // the rigid rotation
        double w = sqrt(a[r][r]), phi[N_MAX], ctc = 0.0;
        for (int i = 0; i < nb; ++i) phi[i] = v[i][r] / sqrt(m->bodies[i].inertia_kgm2);
        for (int i = 0; i < nb; ++i) {
            for (int j = 0; j < nb; ++j) ctc += phi[i] * cmat[i][j] * phi[j];
        }
        md.hz[md.n] = w / (2.0 * DCT_PI);
        md.zeta[md.n] = ctc / (2.0 * w);
        md.even_hub_kinetic[md.n] = even >= 0 ? m->bodies[even].inertia_kgm2 * phi[even] * phi[even] : 0.0;
        ++md.n;
    }
    return md;
}

/// The hub/transfer mode: of the internal modes between the damper mode (20 Hz) and 500 Hz, the
/// one in which the on-coming (even) hub moves most.
static int hub_mode(const modal *md)
{
    int best = -1;
    for (int r = 0; r < md->n; ++r) {
        if (md->hz[r] > 30.0 && md->hz[r] < 500.0 &&
            (best < 0 || md->even_hub_kinetic[r] > md->even_hub_kinetic[best])) {
            best = r;
        }
    }
    return best;
}

static void hub_transfer_mode_should_have_the_stated_damping_ratio(void)
{
    dct_problem *p = NULL;
    dct_problem_error err;
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &p, &err) == DCT_OK);
    char msg[256];
    dct_model *m = p ? dct_model_create(p, msg, sizeof msg) : NULL;
    CHECK(m != NULL);
    if (!m) {
        dct_problem_free(p);
        return;
    }
    modal md = model_modes(m, 1.0);
    int r = hub_mode(&md);
    CHECK(r >= 0);
    if (r >= 0) {
        printf("hub/transfer mode %.1f Hz, zeta %.4f (even hub kinetic energy %.0f %%)\n", md.hz[r], md.zeta[r],
               100.0 * md.even_hub_kinetic[r]);
        CHECK(md.zeta[r] >= 0.027 && md.zeta[r] <= 0.033);
        // The damping_scale run option multiplies C, and zeta is linear in C.
        modal half = model_modes(m, 0.5);
        CHECK(hub_mode(&half) == r);
        CHECK_NEAR(half.zeta[r], 0.5 * md.zeta[r], 1e-6 * md.zeta[r]);
        CHECK_NEAR(half.hz[r], md.hz[r], 1e-9 * md.hz[r]); // K untouched
    }
    dct_model_destroy(m);
    dct_problem_free(p);
}

int main(void)
{
    hub_transfer_mode_should_have_the_stated_damping_ratio();
    return check_report("test_damping");
}
