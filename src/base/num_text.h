// SPDX-License-Identifier: MIT
/// Private: a number as a report's reader sees it. A number that does not exist (a replay that
/// failed leaves an infinite gap, a score over no cases is 0/0) is never printed as inf or nan:
/// markdown shows "—", a CSV field is left empty.
#ifndef DCTCAL_BASE_NUM_TEXT_H
#define DCTCAL_BASE_NUM_TEXT_H

/// The text of one number; pass `.s` to printf's %s. Room for every finite double in "%.*f"
/// (DBL_MAX has 309 digits before the point), so a huge value is never cut to a wrong one.
typedef struct dct_num_text {
    char s[360];
} dct_num_text;

/// v as "%.*f" with `decimals` (0 to 17) digits after the point, or `none` when v is inf or nan.
dct_num_text dct_num_or(double v, int decimals, const char *none);

/// v as "%.*f", or "—" when v is inf or nan: a number in a markdown report.
dct_num_text dct_num(double v, int decimals);

#endif
