// SPDX-License-Identifier: MIT
/// Private: the strict decimal-number grammar shared by the problem-file and the
/// measured-CSV readers (and the command line), and the one escaping of echoed input. strtod alone would also take hex, "1e", leading/trailing junk;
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

/// True when s[0..len) (grammar checked) has a nonzero digit before its exponent: a
/// literal like 5e-400 that strtod turns into 0 is then refused rather than read as 0.
bool dct_decimal_names_nonzero(const char *s, size_t len);

/// True when s[0..len) starts with '-' and names zero (-0, -0.0, -0e5): a signed zero.
bool dct_decimal_is_negative_zero(const char *s, size_t len);

/// Every message that echoes an input value (problem file, measured files, command line)
/// shows it through this: s[0..len) as one printable line, \n \r \t as C escapes and every
/// other control byte (and DEL) as \xHH, so no terminal escape reaches the user's screen.
/// At most max_src source bytes are shown (cut at a UTF-8 character boundary, marked
/// "..."); cap must be at least 4 * max_src + 4. Returns out.
const char *dct_text_shown(char *out, size_t cap, const char *s, size_t len, size_t max_src);

/// A path for a library message: dct_text_shown of its first 1024 bytes, in one of four
/// buffers per thread (a message names at most four paths).
const char *dct_path_shown(const char *path);

#endif
