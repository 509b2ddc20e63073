// SPDX-License-Identifier: MIT
// Gear mesh stiffness (paper eq. 27, Fig. 6) and static transmission error (eq. 28).
// The derivation of the Fourier coefficients is in docs/mesh-and-friction.md.
#include "dctcal/mesh.h"

#include <math.h>
#include <stddef.h>

#include "base/sincos.h"

static const double pi = 3.14159265358979323846;

dct_status dct_mesh_stiffness_init(double k_single_n_per_m, double k_double_n_per_m, double contact_ratio,
                                   unsigned harmonics, dct_mesh_stiffness *out)
{
    if (out == NULL) {
        return DCT_ERR_VALUE;
    }
    // The negated comparisons also reject NaN.
    if (!(k_single_n_per_m > 0.0) || !(k_double_n_per_m >= k_single_n_per_m) || !isfinite(k_double_n_per_m) ||
        !(contact_ratio > 1.0 && contact_ratio < 2.0) || harmonics > DCT_MESH_MAX_HARMONICS) {
        return DCT_ERR_VALUE;
    }
    const double dk = k_double_n_per_m - k_single_n_per_m;
    const double duty = contact_ratio - 1.0;  // fraction of the cycle in double contact
    const double width_rad = 2.0 * pi * duty; // w: double contact for phi mod 2pi in [0, w)
    const double mean = k_single_n_per_m + dk * duty;

    *out = (dct_mesh_stiffness){0};
    out->single_n_per_m = k_single_n_per_m;
    out->double_n_per_m = k_double_n_per_m;
    out->contact_ratio = contact_ratio;
    out->mean_n_per_m = mean;
    out->harmonics = harmonics;
    for (unsigned i = 0; i < harmonics; ++i) {
        const double n = (double)(i + 1);
        const double half = 0.5 * n * width_rad;
        const double sh = sin(half), ch = cos(half);
        // Fourier integrals of the pulse dk on [0, w):
        //   b_n = (1/pi) int_0^w dk sin(n phi) = dk (1 - cos nw)/(n pi) = 2 dk sin^2(nw/2)/(n pi)
        //   a_n = (1/pi) int_0^w dk cos(n phi) = dk sin(nw)/(n pi)     = 2 dk sin(nw/2)cos(nw/2)/(n pi)
        // (half-angle forms: no cancellation in 1 - cos for small nw).
        const double b = 2.0 * dk * sh * sh / (n * pi);
        const double a = 2.0 * dk * sh * ch / (n * pi);
        // a cos + b sin = C sin(n phi + p) with C cos p = b, C sin p = a.
        out->sin_coeff_n_per_m[i] = b;
        out->cos_coeff_n_per_m[i] = a;
        out->amplitude[i] = 2.0 * dk * fabs(sh) / (n * pi) / mean;
        out->phase_rad[i] = atan2(a, b);
    }
    return DCT_OK;
}

double dct_mesh_stiffness_eval(const dct_mesh_stiffness *k, double phi, double *dk_dphi)
{
    // The fused evaluator with no transmission error: one code path for the series.
    static const dct_mesh_te no_te = {0, {0}, {0}};
    double value, slope, e, de;
    dct_mesh_eval(k, &no_te, phi, &value, &slope, &e, &de);
    if (dk_dphi != NULL) {
        *dk_dphi = slope;
    }
    return value;
}

double dct_mesh_stiffness_square(const dct_mesh_stiffness *k, double phi)
{
    const double two_pi = 2.0 * pi;
    double cycle = fmod(phi, two_pi);
    if (cycle < 0.0) {
        cycle += two_pi;
    }
    return cycle < two_pi * (k->contact_ratio - 1.0) ? k->double_n_per_m : k->single_n_per_m;
}

double dct_mesh_te_eval(const double *amplitude_m, const double *phase_rad, unsigned count, double phi, double *de_dphi)
{
    // Deviation from eq. (28): absolute amplitudes (m), no constant term (see the doc).
    double value = 0.0, slope = 0.0;
    for (unsigned i = 0; i < count; ++i) {
        const double n = (double)(i + 1);
        const double arg = n * phi + phase_rad[i];
        value += amplitude_m[i] * sin(arg);
        slope += n * amplitude_m[i] * cos(arg);
    }
    if (de_dphi != NULL) {
        *de_dphi = slope;
    }
    return value;
}

void dct_mesh_te_init(const double *amplitude_m, const double *phase_rad, unsigned count, dct_mesh_te *out)
{
    out->count = count < DCT_MESH_MAX_HARMONICS ? count : DCT_MESH_MAX_HARMONICS;
    for (unsigned i = 0; i < DCT_MESH_MAX_HARMONICS; ++i) {
        out->sin_coeff_m[i] = i < out->count ? amplitude_m[i] * cos(phase_rad[i]) : 0.0;
        out->cos_coeff_m[i] = i < out->count ? amplitude_m[i] * sin(phase_rad[i]) : 0.0;
    }
}

void dct_mesh_eval(const dct_mesh_stiffness *k, const dct_mesh_te *te, double phi, double *k_n_per_m, double *dk_dphi,
                   double *e_m, double *de_dphi)
{
    // One sin/cos, then the Chebyshev recurrence serves both series.
    double s1, c1;
    dct_sincos(phi, &s1, &c1);
    const double two_c1 = 2.0 * c1;
    double s_prev = 0.0, c_prev = 1.0, s = s1, c = c1, n = 1.0;
    double kv = k->mean_n_per_m, dk = 0.0, ev = 0.0, de = 0.0;
    unsigned terms = k->harmonics > te->count ? k->harmonics : te->count;
    for (unsigned i = 0; i < terms; ++i) {
        if (i < k->harmonics) {
            const double bs = k->sin_coeff_n_per_m[i], ac = k->cos_coeff_n_per_m[i];
            kv += bs * s + ac * c;
            dk += n * (bs * c - ac * s);
        }
        if (i < te->count) {
            const double bs = te->sin_coeff_m[i], ac = te->cos_coeff_m[i];
            ev += bs * s + ac * c;
            de += n * (bs * c - ac * s);
        }
        const double s_next = two_c1 * s - s_prev;
        const double c_next = two_c1 * c - c_prev;
        s_prev = s;
        c_prev = c;
        s = s_next;
        c = c_next;
        n += 1.0;
    }
    *k_n_per_m = kv;
    *dk_dphi = dk;
    *e_m = ev;
    *de_dphi = de;
}
