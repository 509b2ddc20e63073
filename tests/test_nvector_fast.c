// SPDX-License-Identifier: MIT
/// The optimised vector kernels must give bit-identical results to SUNDIALS's own
/// serial implementation, for every special case of the coefficients.
#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "sim/nvector_fast.h"

enum {
    N = 57
};

static void fill(N_Vector v, unsigned seed)
{
    double *d = N_VGetArrayPointer(v);
    srand(seed);
    for (int i = 0; i < N; ++i) {
        d[i] = ((double)rand() / RAND_MAX - 0.5) * 3.7e3 * ((i % 5) ? 1.0 : 1e-9);
        if (i == 7) d[i] = 0.0;
    }
}

static bool same(N_Vector a, N_Vector b)
{
    return memcmp(N_VGetArrayPointer(a), N_VGetArrayPointer(b), N * sizeof(double)) == 0;
}

int main(void)
{
    SUNContext ctx;
    SUNContext_Create(NULL, &ctx);
    N_Vector x = N_VNew_Serial(N, ctx), y = N_VNew_Serial(N, ctx), w = N_VNew_Serial(N, ctx);
    N_Vector fast = N_VNew_Serial(N, ctx), ref = N_VNew_Serial(N, ctx);
    dct_nvector_use_fast_kernels(fast);
    fill(x, 1);
    fill(y, 2);
    fill(w, 3);
    const double coef[] = {1.0, -1.0, 0.0, 2.385, -2.385, 0.5, 1e-7};
    const int nc = (int)(sizeof coef / sizeof coef[0]);
    for (int i = 0; i < nc; ++i) {
        for (int j = 0; j < nc; ++j) {
            N_VLinearSum_Serial(coef[i], x, coef[j], y, ref);
            N_VLinearSum(coef[i], x, coef[j], y, fast);
            CHECK(same(fast, ref));
            // In-place forms (z == y, z == x), as CVODE uses them.
            N_VScale_Serial(1.0, y, ref);
            N_VScale_Serial(1.0, y, fast);
            N_VLinearSum_Serial(coef[i], x, coef[j], ref, ref);
            N_VLinearSum(coef[i], x, coef[j], fast, fast);
            CHECK(same(fast, ref));
        }
        N_VScale_Serial(coef[i], x, ref);
        N_VScale(coef[i], x, fast);
        CHECK(same(fast, ref));
        N_VConst_Serial(coef[i], ref);
        N_VConst(coef[i], fast);
        CHECK(same(fast, ref));
        N_VAddConst_Serial(x, coef[i], ref);
        N_VAddConst(x, coef[i], fast);
        CHECK(same(fast, ref));
        N_VCompare_Serial(fabs(coef[i]) * 100.0, x, ref);
        N_VCompare(fabs(coef[i]) * 100.0, x, fast);
        CHECK(same(fast, ref));
    }
    // The fused linear combination against SUNDIALS's unfused definition (N_VScale, then
    // N_VLinearSum(c_j, X_j, 1, z, z)): 1 to 5 vectors, every special coefficient, and z
    // itself at each position after the first or not among the terms at all.
    for (int nvec = 1; nvec <= 5; ++nvec) {
        for (int zpos = 0; zpos < nvec; ++zpos) { // 0: z is not a term
            for (int i = 0; i < nc; ++i) {
                double cv[5];
                N_Vector pool[4] = {x, y, w, x};
                N_Vector xr[5], xf[5];
                for (int k = 0; k < nvec; ++k) {
                    cv[k] = coef[(i + 3 * k) % nc];
                    xr[k] = k == zpos && zpos > 0 ? ref : pool[k % 4];
                    xf[k] = k == zpos && zpos > 0 ? fast : pool[k % 4];
                }
                N_VScale_Serial(1.0, w, ref); // z's value before, when it is a term
                N_VScale_Serial(1.0, w, fast);
                N_VScale_Serial(cv[0], xr[0], ref);
                for (int k = 1; k < nvec; ++k) {
                    N_VLinearSum_Serial(cv[k], xr[k], 1.0, ref, ref);
                }
                CHECK(N_VLinearCombination(nvec, cv, xf, fast) == 0);
                CHECK(same(fast, ref));
            }
        }
    }
    CHECK(fast->ops->nvlinearcombination != NULL);
    // Reductions called through the cloned vector's table must match bit for bit.
    N_VScale_Serial(1.0, x, fast);
    CHECK(N_VWrmsNorm(fast, w) == N_VWrmsNorm_Serial(x, w));
    CHECK(N_VWrmsNormMask(fast, w, y) == N_VWrmsNormMask_Serial(x, w, y));
    CHECK(N_VWSqrSumLocal(fast, w) == N_VWSqrSumLocal_Serial(x, w));
    CHECK(N_VDotProd(fast, y) == N_VDotProd_Serial(x, y));
    CHECK(N_VMaxNorm(fast) == N_VMaxNorm_Serial(x));
    CHECK(N_VMin(fast) == N_VMin_Serial(x));
    N_VProd_Serial(x, y, ref);
    N_VProd(x, y, fast);
    CHECK(same(fast, ref));
    N_VDiv_Serial(x, w, ref);
    N_VDiv(x, w, fast);
    CHECK(same(fast, ref));
    N_VAbs_Serial(x, ref);
    N_VAbs(x, fast);
    CHECK(same(fast, ref));
    N_VInv_Serial(w, ref);
    N_VInv(w, fast);
    CHECK(same(fast, ref));
    CHECK(N_VInvTest(x, fast) == N_VInvTest_Serial(x, ref));
    CHECK(same(fast, ref));
    // Clones inherit the kernels (CVODES clones its work vectors from y).
    N_Vector clone = N_VClone(fast);
    CHECK(clone->ops->nvwrmsnorm == fast->ops->nvwrmsnorm);
    CHECK(clone->ops->nvwrmsnorm != ref->ops->nvwrmsnorm);
    N_VDestroy(clone);
    N_VDestroy(x);
    N_VDestroy(y);
    N_VDestroy(w);
    N_VDestroy(fast);
    N_VDestroy(ref);
    SUNContext_Free(&ctx);
    return check_report("test_nvector_fast");
}
