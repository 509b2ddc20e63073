// SPDX-License-Identifier: MIT
/// The JSON number writer (json_number.h).
#include "base/json_number.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

dct_json_text dct_json_number(double v, int digits)
{
    dct_json_text out;
    if (!isfinite(v)) {
        snprintf(out.text, sizeof out.text, "null");
        return out;
    }
    if (digits >= 1 && digits <= 17) {
        snprintf(out.text, sizeof out.text, "%.*g", digits, v);
        return out;
    }
    for (int p = 1; p <= 17; ++p) {
        snprintf(out.text, sizeof out.text, "%.*g", p, v);
        if (strtod(out.text, NULL) == v) {
            break;
        }
    }
    return out;
}
