// SPDX-License-Identifier: MIT
/// Gear mesh stiffness and static transmission error (paper eq. 27, 28).
///
/// Mesh phase convention: phi = z_driver * theta_driver (rad), so one mesh cycle
/// (one base pitch) is 2*pi of phi. Within a cycle the pair is in double-tooth
/// contact for phi mod 2*pi in [0, 2*pi*(eps - 1)) and in single-tooth contact for
/// the rest, eps being the contact ratio (1 < eps < 2).
#ifndef DCTCAL_MESH_H
#define DCTCAL_MESH_H

#include "dctcal/status.h"

#define DCT_MESH_MAX_HARMONICS 15

/// Fourier form of the square-wave mesh stiffness:
/// k(phi) = mean * (1 + sum_i amplitude[i] * sin((i+1)*phi + phase_rad[i])).
typedef struct dct_mesh_stiffness {
    double single_n_per_m;     ///< k_sg
    double double_n_per_m;     ///< k_db
    double contact_ratio;      ///< eps
    double mean_n_per_m;       ///< k_sg + (k_db - k_sg)*(eps - 1)
    unsigned harmonics;        ///< 0..DCT_MESH_MAX_HARMONICS terms used
    double amplitude[DCT_MESH_MAX_HARMONICS]; ///< relative to mean (k-hat of eq. 27)
    double phase_rad[DCT_MESH_MAX_HARMONICS];
} dct_mesh_stiffness;

/// Contact ratio of a standard spur pair (addendum = module), from involute geometry.
double dct_mesh_contact_ratio(unsigned teeth_driver, unsigned teeth_driven, double module_mm,
                              double pressure_angle_deg);

/// Fills the Fourier coefficients. DCT_ERR_VALUE unless 0 < k_single <= k_double,
/// 1 < contact_ratio < 2 and harmonics <= DCT_MESH_MAX_HARMONICS.
dct_status dct_mesh_stiffness_init(double k_single_n_per_m, double k_double_n_per_m,
                                   double contact_ratio, unsigned harmonics, dct_mesh_stiffness *out);

/// Fourier stiffness at mesh phase phi (N/m); *dk_dphi (may be NULL) gets dk/dphi.
double dct_mesh_stiffness_eval(const dct_mesh_stiffness *k, double phi, double *dk_dphi);

/// The exact square wave the series approximates (N/m).
double dct_mesh_stiffness_square(const dct_mesh_stiffness *k, double phi);

/// Static transmission error e(phi) = sum_i amplitude_m[i]*sin((i+1)*phi + phase_rad[i]) (m);
/// *de_dphi (may be NULL) gets de/dphi.
double dct_mesh_te_eval(const double *amplitude_m, const double *phase_rad, unsigned count,
                        double phi, double *de_dphi);

#endif
