// SPDX-License-Identifier: MIT
#include "base/num_text.h"

#include <math.h>
#include <stdio.h>

dct_num_text dct_num_or(double v, int decimals, const char *none)
{
    dct_num_text t;
    if (decimals < 0) decimals = 0;
    if (decimals > 17) decimals = 17;
    if (isfinite(v))
        snprintf(t.s, sizeof t.s, "%.*f", decimals, v);
    else
        snprintf(t.s, sizeof t.s, "%s", none);
    return t;
}

dct_num_text dct_num(double v, int decimals)
{
    return dct_num_or(v, decimals, "\u2014");
}
