// SPDX-License-Identifier: MIT
/// Private: the findings of one table entry that the pictures mark and the report
/// highlights, computed from the entry itself and its neighbours on the life axis with
/// the rules of dctcal/tables.h (docs/report.md).
#ifndef DCTCAL_TABLES_FLAGS_H
#define DCTCAL_TABLES_FLAGS_H

#include <stddef.h>

#include "dctcal/tables.h"

enum {
    DCT_TF_RR_LOWER = 1u << 0,    ///< rise rate on its lower search bound
    DCT_TF_RR_UPPER = 1u << 1,    ///< rise rate on its upper search bound
    DCT_TF_PM_LOWER = 1u << 2,    ///< max pressure on its lower bound (problem bound or reserve)
    DCT_TF_PM_UPPER = 1u << 3,    ///< max pressure on its upper bound
    DCT_TF_COST = 1u << 4,        ///< cost > DCT_TABLES_ENTRY_COST_RATIO x best cost
    DCT_TF_INFEASIBLE = 1u << 5,  ///< the table's calibration is infeasible
    DCT_TF_RESERVE = 1u << 6,     ///< capacity ratio below the reserve factor
    DCT_TF_RR_JUMP = 1u << 7,     ///< rise rate jumps from the previous life point
    DCT_TF_PM_JUMP = 1u << 8,     ///< max pressure jumps from the previous life point
    DCT_TF_RR_REVERSAL = 1u << 9, ///< rise rate curve turns here, and turns too often
    DCT_TF_PM_REVERSAL = 1u << 10 ///< max pressure curve turns here, and turns too often
};

/// Findings that concern the rise-rate cell, the max-pressure cell, and both.
#define DCT_TF_BOTH    (DCT_TF_COST | DCT_TF_INFEASIBLE)
#define DCT_TF_RR_MASK (DCT_TF_RR_LOWER | DCT_TF_RR_UPPER | DCT_TF_RR_JUMP | DCT_TF_RR_REVERSAL | DCT_TF_BOTH)
#define DCT_TF_PM_MASK                                                                                                 \
    (DCT_TF_PM_LOWER | DCT_TF_PM_UPPER | DCT_TF_PM_JUMP | DCT_TF_PM_REVERSAL | DCT_TF_RESERVE | DCT_TF_BOTH)

/// The findings of one entry alone (bounds, cost ratio, feasibility, reserve).
unsigned dct_tables_entry_flags(const dct_tables *t, const dct_tables_row *r);

/// The findings of life row i of level l: the entry's own plus jumps from the previous
/// life point and direction changes of a curve that changes direction more than
/// DCT_TABLES_MAX_REVERSALS times. t must have passed dct_tables_check.
unsigned dct_tables_life_flags(const dct_tables *t, size_t level, size_t i);

/// cost / best_cost, or NAN when best_cost is not positive.
double dct_tables_cost_ratio(const dct_tables_row *r);

/// One sentence per finding in `flags` (restricted by the caller to a cell's mask),
/// separated by "; ", with the numbers, into out (always NUL-terminated).
void dct_tables_flags_text(const dct_tables *t, const dct_tables_row *r, const dct_tables_row *prev, unsigned flags,
                           char *out, size_t out_size);

/// The precondition of every picture and of the report: the shape the view promises
/// (levels, rows level-major with matching level indices) and dct_tables_check without
/// errors. DCT_OK, or DCT_ERR_VALUE with the first error in msg (prefixed by `what`).
dct_status dct_tables_view_ok(const dct_tables *t, const char *what, char *msg, size_t msg_size);

/// Writes into msg (when msg_size > 0; always NUL-terminated).
void dct_tables_msg(char *msg, size_t msg_size, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif
