// SPDX-License-Identifier: MIT
/// Optimised kernels for CVODES's serial vectors.
///
/// Debian 12's libsundials 6.4.1 is built without optimisation: `objdump -d` of
/// N_VWSqrSumLocal_Serial in libsundials_cvodes.so shows every loop variable spilled to
/// the stack (-O0 code), and `perf` put 25 % of a full-fidelity shift in that one kernel.
/// Replacing the hot operations in the vector's ops table (CVODES clones its work
/// vectors from ours, so they inherit the table) removes that cost. Every kernel does
/// the same floating-point operations in the same order as SUNDIALS's serial version,
/// so results are bit-identical to the library's own (tests/test_nvector_fast.c).
#include "sim/nvector_fast.h"

#include <math.h>
#include <nvector/nvector_serial.h>

#define LEN(v)  NV_LENGTH_S(v)
#define DATA(v) NV_DATA_S(v)

static void linear_sum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *yd = DATA(y);
    sunrealtype *zd = DATA(z);
    // SUNDIALS factors the common coefficient out in these two cases; so do we.
    if (a == b && !(a == 1.0) && !(a == -1.0)) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
        return;
    }
    if (a == -b && !(a == 1.0) && !(a == -1.0)) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
        return;
    }
    if (a == 1.0 && b == 1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
        return;
    }
    if (a == 1.0 && b == -1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] - yd[i];
        return;
    }
    if (a == -1.0 && b == 1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = yd[i] - xd[i];
        return;
    }
    if (b == 1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + yd[i];
        return;
    }
    if (a == 1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] + xd[i];
        return;
    }
    if (b == -1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] - yd[i];
        return;
    }
    if (a == -1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] - xd[i];
        return;
    }
    for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xd[i]) + (b * yd[i]);
}

/// z = c[0] X[0] + ... + c[nvec-1] X[nvec-1]: ERKStep's stages and solutions. SUNDIALS
/// without a fused kernel computes N_VScale(c[0], X[0], z), then N_VLinearSum(c[j], X[j],
/// 1, z, z) for each j: a dispatched pass over z per vector. This does the same operations
/// in the same order per element (bit-identical: 1 x and -1 x are exact, so c x + z equals
/// x + z and z - x there), two vectors per pass over z. X[j] may be z itself.
static int linear_combination(int nvec, sunrealtype *c, N_Vector *X, N_Vector z)
{
    sunindextype n = LEN(z);
    sunrealtype *zd = DATA(z);
    const sunrealtype c0 = c[0], *x0 = DATA(X[0]);
    for (sunindextype i = 0; i < n; ++i) zd[i] = c0 * x0[i];
    int j = 1;
    for (; j + 1 < nvec; j += 2) {
        const sunrealtype a = c[j], b = c[j + 1], *xa = DATA(X[j]), *xb = DATA(X[j + 1]);
        if (xa == zd || xb == zd) { // z among the terms: one vector per pass, in order
            break;
        }
        for (sunindextype i = 0; i < n; ++i) zd[i] = (b * xb[i]) + ((a * xa[i]) + zd[i]);
    }
    for (; j < nvec; ++j) {
        const sunrealtype a = c[j], *xa = DATA(X[j]);
        for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xa[i]) + zd[i];
    }
    return 0;
}

static void vconst(sunrealtype c, N_Vector z)
{
    sunindextype n = LEN(z);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

static void prod(N_Vector x, N_Vector y, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *yd = DATA(y);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}

static void vdiv(N_Vector x, N_Vector y, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *yd = DATA(y);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] / yd[i];
}

static void scale(sunrealtype c, N_Vector x, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    if (c == 1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i];
    } else if (c == -1.0) {
        for (sunindextype i = 0; i < n; ++i) zd[i] = -xd[i];
    } else {
        for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
    }
}

static void vabs(N_Vector x, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = fabs(xd[i]);
}

static void inv(N_Vector x, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}

static void add_const(N_Vector x, sunrealtype b, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}

static sunrealtype dot(N_Vector x, N_Vector y)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *yd = DATA(y);
    sunrealtype sum = 0.0;
    for (sunindextype i = 0; i < n; ++i) sum += xd[i] * yd[i];
    return sum;
}

static sunrealtype max_norm(N_Vector x)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype m = 0.0;
    for (sunindextype i = 0; i < n; ++i) {
        if (fabs(xd[i]) > m) m = fabs(xd[i]);
    }
    return m;
}

static sunrealtype wsqr_sum(N_Vector x, N_Vector w)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *wd = DATA(w);
    sunrealtype sum = 0.0;
    for (sunindextype i = 0; i < n; ++i) {
        sunrealtype p = xd[i] * wd[i];
        sum += p * p;
    }
    return sum;
}

static sunrealtype wsqr_sum_mask(N_Vector x, N_Vector w, N_Vector id)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x), *wd = DATA(w), *idd = DATA(id);
    sunrealtype sum = 0.0;
    for (sunindextype i = 0; i < n; ++i) {
        if (idd[i] > 0.0) {
            sunrealtype p = xd[i] * wd[i];
            sum += p * p;
        }
    }
    return sum;
}

static sunrealtype wrms_norm(N_Vector x, N_Vector w)
{
    return sqrt(wsqr_sum(x, w) / (sunrealtype)LEN(x));
}

static sunrealtype wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id)
{
    return sqrt(wsqr_sum_mask(x, w, id) / (sunrealtype)LEN(x));
}

static sunrealtype vmin(N_Vector x)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype m = xd[0];
    for (sunindextype i = 1; i < n; ++i) {
        if (xd[i] < m) m = xd[i];
    }
    return m;
}

static void compare(sunrealtype c, N_Vector x, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = fabs(xd[i]) >= c ? 1.0 : 0.0;
}

static sunbooleantype inv_test(N_Vector x, N_Vector z)
{
    sunindextype n = LEN(x);
    const sunrealtype *xd = DATA(x);
    sunrealtype *zd = DATA(z);
    sunbooleantype ok = SUNTRUE;
    for (sunindextype i = 0; i < n; ++i) {
        if (xd[i] == 0.0) {
            ok = SUNFALSE;
        } else {
            zd[i] = 1.0 / xd[i];
        }
    }
    return ok;
}

void dct_nvector_use_fast_kernels(N_Vector v)
{
    N_Vector_Ops ops = v->ops;
    ops->nvlinearsum = linear_sum;
    ops->nvlinearcombination = linear_combination;
    ops->nvconst = vconst;
    ops->nvprod = prod;
    ops->nvdiv = vdiv;
    ops->nvscale = scale;
    ops->nvabs = vabs;
    ops->nvinv = inv;
    ops->nvaddconst = add_const;
    ops->nvdotprod = dot;
    ops->nvmaxnorm = max_norm;
    ops->nvwrmsnorm = wrms_norm;
    ops->nvwrmsnormmask = wrms_norm_mask;
    ops->nvmin = vmin;
    ops->nvcompare = compare;
    ops->nvinvtest = inv_test;
    ops->nvdotprodlocal = dot;
    ops->nvmaxnormlocal = max_norm;
    ops->nvminlocal = vmin;
    ops->nvinvtestlocal = inv_test;
    ops->nvwsqrsumlocal = wsqr_sum;
    ops->nvwsqrsummasklocal = wsqr_sum_mask;
}
