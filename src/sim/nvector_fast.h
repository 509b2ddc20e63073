// SPDX-License-Identifier: MIT
/// Optimised serial-vector kernels installed into a CVODES vector (see nvector_fast.c).
#ifndef DCTCAL_NVECTOR_FAST_H
#define DCTCAL_NVECTOR_FAST_H

#include <sundials/sundials_nvector.h>

/// Replaces the hot operations of a serial N_Vector's ops table by optimised kernels with
/// bit-identical results. Vectors cloned from v afterwards inherit them.
void dct_nvector_use_fast_kernels(N_Vector v);

#endif
