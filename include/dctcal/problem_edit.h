// SPDX-License-Identifier: MIT
/// Editing a problem file as YAML (src/problem/edit.c): load the file's node tree (libyaml),
/// set values at key paths, write the result. What `dctcal recalibrate` uses to turn the
/// nominal problem into one vehicle's problem: every key the user wrote is kept (order, quoting,
/// values), only the edited ones change; the comments are not kept (libyaml drops them), so the
/// writer puts a header of its own.
///
/// A key path is the loader's (docs/problem-format.md): keys joined by '.', sequence entries by
/// [i] from 0: "bodies[2].inertia_kgm2", "frictions[0].stages[1].mu_k", "effects.drag.torque_nm".
/// Setting a path creates the mappings and sequences it goes through when a key is missing, and
/// appends a new entry for the index one past a sequence's end; any other index must exist.
#ifndef DCTCAL_PROBLEM_EDIT_H
#define DCTCAL_PROBLEM_EDIT_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dct_problem_doc dct_problem_doc;

/// Reads the YAML of a problem file (one document whose top level is a mapping; no aliases).
/// It does not validate the problem: load the written file with dct_problem_load for that.
/// DCT_ERR_IO or DCT_ERR_PARSE with "FILE: ..." in err.
dct_status dct_problem_doc_read(const char *path, dct_problem_doc **out, char *err, size_t err_size);
void dct_problem_doc_free(dct_problem_doc *doc);

/// Sets the scalar at path to v, written by dct_number_text (v finite; -0 is written 0, which
/// the loader requires).
dct_status dct_problem_doc_set_number(dct_problem_doc *doc, const char *path, double v, char *err, size_t err_size);
/// Sets a plain scalar (an enum word, a boolean): the text is written as given, unquoted.
dct_status dct_problem_doc_set_word(dct_problem_doc *doc, const char *path, const char *word, char *err,
                                    size_t err_size);
/// Sets a double-quoted string scalar.
dct_status dct_problem_doc_set_string(dct_problem_doc *doc, const char *path, const char *text, char *err,
                                      size_t err_size);
/// Sets a flow sequence of numbers ([a, b, c]).
dct_status dct_problem_doc_set_numbers(dct_problem_doc *doc, const char *path, const double *v, size_t count, char *err,
                                       size_t err_size);
/// Removes the key at path (and its value); DCT_OK when it is absent.
dct_status dct_problem_doc_remove(dct_problem_doc *doc, const char *path, char *err, size_t err_size);
/// True when the key at path is present.
bool dct_problem_doc_has(const dct_problem_doc *doc, const char *path);

/// Writes the document to path atomically (fsutil.h), after `header` (lines of text, each
/// written with "# " before it; may be NULL). DCT_ERR_IO.
dct_status dct_problem_doc_write(const dct_problem_doc *doc, const char *path, const char *header, char *err,
                                 size_t err_size);

/// The shortest text of v that reads back to the same double: plain decimals ("%.*f") for
/// 1e-4 <= |v| < 1e15 when they take at most 24 characters, else "%.*g" (at most 17 digits).
void dct_number_text(double v, char *out, size_t out_size);

#ifdef __cplusplus
}
#endif

#endif
