// SPDX-License-Identifier: MIT
/// Private: the strict decimal-number grammar shared by the problem-file and the
/// measured-CSV readers. strtod alone would also take hex, "1e", leading/trailing junk;
/// libcyaml would read "1.0abc" as 1. Both readers check the text against this grammar
/// first, then convert with strtod; each names its own non-finite spellings (YAML's
/// ".inf", CSV's "nan(...)").
#ifndef DCTCAL_DECIMAL_H
#define DCTCAL_DECIMAL_H

#include <stdbool.h>
#include <stddef.h>

/// True when s[0..len) is a whole decimal number:
/// [+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?
bool dct_decimal_syntax_ok(const char *s, size_t len);

#endif
