// SPDX-License-Identifier: MIT
/// Private: the one way every JSON file of the project writes a number. JSON has no NaN
/// or Infinity, and printf's "inf"/"nan" make a file no JSON reader accepts: a number
/// that is not finite is written as null (docs/diagnose.md, docs/metrics.md).
#ifndef DCTCAL_JSON_NUMBER_H
#define DCTCAL_JSON_NUMBER_H

/// A number's JSON text, returned by value so that several can sit in one printf:
/// printf("%s %s", dct_json_number(a, 0).text, dct_json_number(b, 6).text).
typedef struct dct_json_text {
    char text[40];
} dct_json_text;

/// `v` with `digits` significant digits (1..17), or with 0 the shortest text that reads
/// back as exactly v; "null" when v is NaN or infinite.
dct_json_text dct_json_number(double v, int digits);

#endif
