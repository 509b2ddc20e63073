// SPDX-License-Identifier: MIT
/// Persistent evaluation store: one SQLite database of `dct_eval` records, written as
/// each evaluation completes and read back on `--resume` (docs/search.md, "Store").
///
/// Table `evals`, one row per (problem, stage, x bits): key text
/// "<problem>|<stage>|<x0 bits hex>|<x1 bits hex>" (the 16-digit hex of the IEEE-754
/// bit pattern, so the key is method-independent and exact), every record field as
/// REAL / INTEGER / TEXT. WAL journal, one transaction per record: a SIGKILL at any
/// moment loses at most the record in flight, never a committed one, and never leaves
/// a partial row. x is read back from the hex bits (bit-exact, -0.0 included); the
/// other doubles from REAL columns are bit-exact except that SQLite stores NaN as NULL
/// (read back as NAN) and folds -0.0 into +0.0 in REAL columns.
///
/// Thread-safe: one connection per store guarded by a mutex, so threads of one
/// process may write concurrently; other processes wait up to busy_timeout_ms.
#ifndef DCTCAL_EVALSTORE_H
#define DCTCAL_EVALSTORE_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/search.h"
#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Schema version written to the `meta` table; a store with another version is refused.
#define DCT_EVALSTORE_SCHEMA_VERSION 1

/// How to open a store. Fill with dct_evalstore_def_default().
typedef struct dct_evalstore_def {
    bool durable;        ///< synchronous=FULL (survives power loss, one fsync per record)
                         ///< instead of NORMAL (survives a process kill). Default true
    int busy_timeout_ms; ///< wait for another process's lock [ms], >= 0. Default 5000
    bool read_only;      ///< open an existing store without writing. Default false
} dct_evalstore_def;

/// durable = true, busy_timeout_ms = 5000, read_only = false.
dct_evalstore_def dct_evalstore_def_default(void);

/// Opens (creating if needed, unless read_only) the store at `path` and sets WAL mode.
/// *out is NULL on failure. DCT_ERR_IO (cannot open / not a database / WAL refused,
/// message in msg), DCT_ERR_VALUE (schema version mismatch), DCT_ERR_NOMEM.
dct_status dct_evalstore_open(const char *path, const dct_evalstore_def *def, dct_evalstore **out, char *msg,
                              size_t msg_size);
/// Closes a store (checkpoints the WAL). Accepts NULL.
void dct_evalstore_close(dct_evalstore *store);

/// Writes one record (insert or replace by key) in its own transaction.
/// DCT_ERR_VALUE for a bad problem/stage name (empty, '|' or control characters),
/// DCT_ERR_IO on a database error (message kept, see dct_evalstore_last_error).
dct_status dct_evalstore_put(dct_evalstore *store, const char *problem, const char *stage, const dct_eval *e);

/// Reads the record of x, if any, into *out; *found says whether it exists.
dct_status dct_evalstore_get(dct_evalstore *store, const char *problem, const char *stage,
                             const double x[DCT_SEARCH_DIM], dct_eval *out, bool *found);

/// Reads every record of (problem, stage) in write order into a malloc'ed array
/// (*records, caller frees with free(); NULL when *count is 0).
dct_status dct_evalstore_read_all(dct_evalstore *store, const char *problem, const char *stage, dct_eval **records,
                                  size_t *count);

/// Number of records of (problem, stage); problem == NULL counts every record.
dct_status dct_evalstore_count(dct_evalstore *store, const char *problem, const char *stage, size_t *count);

/// Resume: prefills `cache` with every record of (problem, stage) so that no stored
/// point is evaluated again. skip_failed = true leaves failed records out so that they
/// are evaluated again (e.g. after a solver fix). *loaded (may be NULL) gets the count.
dct_status dct_evalstore_load(dct_evalstore *store, const char *problem, const char *stage, dct_search_cache *cache,
                              bool skip_failed, size_t *loaded);

/// Called after each record dct_evalstore_put committed, in the putting thread and outside
/// the store's lock (an MPI worker forwards its records to the master's store this way).
typedef void (*dct_evalstore_put_hook)(void *user, const char *problem, const char *stage, const dct_eval *e);

/// Sets (or with hook NULL removes) the put hook; user is borrowed. Not thread-safe against
/// concurrent puts: set it before the store is shared.
void dct_evalstore_set_put_hook(dct_evalstore *store, dct_evalstore_put_hook hook, void *user);

/// Copies "'PATH': <last error message>" of this store (thread-safe). Returns buf.
char *dct_evalstore_last_error(dct_evalstore *store, char *buf, size_t size);

#ifdef __cplusplus
}
#endif

#endif
