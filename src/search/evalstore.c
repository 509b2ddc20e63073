// SPDX-License-Identifier: MIT
/// SQLite evaluation store (schema and semantics: include/dctcal/evalstore.h and
/// docs/search.md, "Store").
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sqlite3.h>

#include "base/decimal.h"
#include "base/grow.h"
#include "dctcal/evalstore.h"
#include "search/search_impl.h"

struct dct_evalstore {
    sqlite3 *db;
    sqlite3_stmt *insert; ///< prepared once, reused under the mutex
    sqlite3_stmt *get;
    pthread_mutex_t lock; ///< one connection, many threads: every use is serialised
    char errmsg[256];
    char *path;                      ///< for the messages
    dct_evalstore_put_hook put_hook; ///< may be NULL
    void *put_user;
};

static const char schema_sql[] = "CREATE TABLE IF NOT EXISTS meta(name TEXT PRIMARY KEY, value TEXT NOT NULL);"
                                 "CREATE TABLE IF NOT EXISTS evals("
                                 " key TEXT PRIMARY KEY," // problem|stage|x0 bits|x1 bits
                                 " problem TEXT NOT NULL,"
                                 " stage TEXT NOT NULL,"
                                 " x0_bits TEXT NOT NULL," // 16 hex digits of the IEEE-754 pattern (exact)
                                 " x1_bits TEXT NOT NULL,"
                                 " x0 REAL NOT NULL,"
                                 " x1 REAL NOT NULL,"
                                 " hub_speed_std_rpm REAL," // NULL = NaN
                                 " stick_slip_count INTEGER NOT NULL,"
                                 " friction_loss_j REAL,"
                                 " shift_time_s REAL,"
                                 " cost REAL,"
                                 " smooth_cost REAL,"
                                 " g0 REAL,"
                                 " g1 REAL,"
                                 " feasible INTEGER NOT NULL,"
                                 " status INTEGER NOT NULL," // dct_status code
                                 " status_name TEXT NOT NULL,"
                                 " reason TEXT NOT NULL,"
                                 " wall_s REAL);"
                                 "CREATE INDEX IF NOT EXISTS evals_problem_stage ON evals(problem, stage);";

#define COLUMNS                                                                                                        \
    "key, problem, stage, x0_bits, x1_bits, x0, x1, hub_speed_std_rpm, stick_slip_count, friction_loss_j, "            \
    "shift_time_s, cost, smooth_cost, g0, g1, feasible, status, status_name, reason, wall_s"

static const char insert_sql[] =
    "INSERT OR REPLACE INTO evals(" COLUMNS ") VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)";
static const char get_sql[] = "SELECT " COLUMNS " FROM evals WHERE key = ?";
static const char all_sql[] = "SELECT " COLUMNS " FROM evals WHERE problem = ? AND stage = ? ORDER BY rowid";

dct_evalstore_def dct_evalstore_def_default(void)
{
    dct_evalstore_def d = {.durable = true, .busy_timeout_ms = 5000, .read_only = false};
    return d;
}

static void set_err(dct_evalstore *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->errmsg, sizeof s->errmsg, fmt, ap);
    va_end(ap);
}

char *dct_evalstore_last_error(dct_evalstore *store, char *buf, size_t size)
{
    if (!buf || size == 0) return buf;
    if (!store) {
        snprintf(buf, size, "no store");
        return buf;
    }
    pthread_mutex_lock(&store->lock);
    snprintf(buf, size, "'%s': %s", store->path ? store->path : "", store->errmsg);
    pthread_mutex_unlock(&store->lock);
    return buf;
}

static void bits_hex(double v, char out[17])
{
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    snprintf(out, 17, "%016" PRIx64, b);
}

static bool hex_bits(const char *s, double *v)
{
    if (!s || strlen(s) != 16) return false;
    uint64_t b = 0;
    for (int i = 0; i < 16; ++i) {
        char c = s[i];
        unsigned d = c >= '0' && c <= '9' ? (unsigned)(c - '0') : c >= 'a' && c <= 'f' ? (unsigned)(c - 'a' + 10) : 16u;
        if (d > 15) return false;
        b = (b << 4) | d;
    }
    memcpy(v, &b, sizeof *v);
    return true;
}

static void make_key(char *buf, size_t size, const char *problem, const char *stage, const char hx0[17],
                     const char hx1[17])
{
    snprintf(buf, size, "%s|%s|%s|%s", problem, stage, hx0, hx1);
}

static int exec(sqlite3 *db, const char *sql, char *msg, size_t size)
{
    char *err = NULL;
    int rc = sqlite3_exec(db, sql, NULL, NULL, &err);
    if (rc != SQLITE_OK && msg && size) snprintf(msg, size, "%s", err ? err : sqlite3_errstr(rc));
    sqlite3_free(err);
    return rc;
}

/// First column of the first row of a one-value query, as text (buf "" when none).
static int query_text(sqlite3 *db, const char *sql, char *buf, size_t size)
{
    sqlite3_stmt *st = NULL;
    buf[0] = '\0';
    int rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
        if (rc == SQLITE_ROW) {
            const unsigned char *t = sqlite3_column_text(st, 0);
            snprintf(buf, size, "%s", t ? (const char *)t : "");
            rc = SQLITE_OK;
        } else if (rc == SQLITE_DONE) {
            rc = SQLITE_OK;
        }
    }
    sqlite3_finalize(st);
    return rc;
}

static void emsg(char *msg, size_t size, const char *path, const char *what, const char *detail)
{
    if (msg && size) // the path's control characters escaped (docs/cli.md "Echoed values")
        snprintf(msg, size, "evaluation store \"%s\": %s: %s", dct_path_shown(path), what, detail);
}

dct_status dct_evalstore_open(const char *path, const dct_evalstore_def *def, dct_evalstore **out, char *msg,
                              size_t msg_size)
{
    *out = NULL;
    dct_evalstore_def d = def ? *def : dct_evalstore_def_default();
    if (!path || !*path || d.busy_timeout_ms < 0) {
        emsg(msg, msg_size, path ? path : "(null)", "bad arguments", "expected a path and busy_timeout_ms >= 0");
        return DCT_ERR_VALUE;
    }
    dct_evalstore *s = calloc(1, sizeof *s);
    if (!s) return DCT_ERR_NOMEM;
    s->path = strdup(path);
    if (!s->path || pthread_mutex_init(&s->lock, NULL) != 0) {
        free(s->path);
        free(s);
        return DCT_ERR_NOMEM;
    }
    int flags = d.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
    // NOFOLLOW: a link planted where the store goes must never redirect its writes.
    int rc = sqlite3_open_v2(path, &s->db, flags | SQLITE_OPEN_FULLMUTEX | SQLITE_OPEN_NOFOLLOW, NULL);
    char detail[512] = "";
    dct_status st = DCT_OK;
    if (rc != SQLITE_OK) {
        emsg(msg, msg_size, path, "cannot open", s->db ? sqlite3_errmsg(s->db) : sqlite3_errstr(rc));
        st = DCT_ERR_IO;
        goto fail;
    }
    sqlite3_extended_result_codes(s->db, 1);
    sqlite3_busy_timeout(s->db, d.busy_timeout_ms);
    // Before anything is changed: another program's database (a table that is not ours) is
    // refused untouched, and a file that is no database says so.
    char foreign[128];
    rc = query_text(s->db,
                    "SELECT name FROM sqlite_master WHERE type IN ('table', 'view') AND name NOT IN ('meta', 'evals') "
                    "AND name NOT LIKE 'sqlite\\_%' ESCAPE '\\' "
                    "LIMIT 1",
                    foreign, sizeof foreign);
    if (rc != SQLITE_OK || foreign[0]) {
        if (rc == SQLITE_NOTADB || rc == SQLITE_OK)
            snprintf(detail, sizeof detail, "%s%.100s%s (expected an evaluation store made by dctcal, or a new file)",
                     rc == SQLITE_OK ? "it holds another program's table '" : sqlite3_errmsg(s->db),
                     rc == SQLITE_OK ? foreign : "", rc == SQLITE_OK ? "'" : "");
        else
            snprintf(detail, sizeof detail, "%s", sqlite3_errmsg(s->db));
        emsg(msg, msg_size, path,
             rc == SQLITE_NOTADB ? "not a database"
             : rc == SQLITE_OK   ? "not an evaluation store"
                                 : "cannot read it",
             detail);
        st = rc == SQLITE_OK ? DCT_ERR_VALUE : DCT_ERR_IO;
        goto fail;
    }
    if (!d.read_only) {
        // WAL: a commit is one append to the log; a killed writer leaves at most an
        // uncommitted tail, which the next open ignores.
        char mode[32];
        rc = query_text(s->db, "PRAGMA journal_mode=WAL", mode, sizeof mode);
        if (rc != SQLITE_OK || strcmp(mode, "wal") != 0) {
            snprintf(detail, sizeof detail, "journal_mode is \"%s\" (%s), expected \"wal\"", mode,
                     rc == SQLITE_OK ? "refused" : sqlite3_errmsg(s->db));
            emsg(msg, msg_size, path, "cannot use WAL", detail);
            st = DCT_ERR_IO;
            goto fail;
        }
        if (exec(s->db, d.durable ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=NORMAL", detail, sizeof detail) !=
                SQLITE_OK ||
            exec(s->db, schema_sql, detail, sizeof detail) != SQLITE_OK) {
            emsg(msg, msg_size, path, "cannot create the schema", detail);
            st = DCT_ERR_IO;
            goto fail;
        }
        char sql[128];
        snprintf(sql, sizeof sql, "INSERT OR IGNORE INTO meta(name, value) VALUES('schema_version', '%d')",
                 DCT_EVALSTORE_SCHEMA_VERSION);
        if (exec(s->db, sql, detail, sizeof detail) != SQLITE_OK) {
            emsg(msg, msg_size, path, "cannot write the schema version", detail);
            st = DCT_ERR_IO;
            goto fail;
        }
    }
    char version[32];
    rc = query_text(s->db, "SELECT value FROM meta WHERE name = 'schema_version'", version, sizeof version);
    if (rc != SQLITE_OK) {
        emsg(msg, msg_size, path, "not an evaluation store", sqlite3_errmsg(s->db));
        st = DCT_ERR_IO;
        goto fail;
    }
    if (atoi(version) != DCT_EVALSTORE_SCHEMA_VERSION) {
        snprintf(detail, sizeof detail, "schema_version = \"%s\", expected %d", version, DCT_EVALSTORE_SCHEMA_VERSION);
        emsg(msg, msg_size, path, "incompatible store", detail);
        st = DCT_ERR_VALUE;
        goto fail;
    }
    if ((!d.read_only && sqlite3_prepare_v2(s->db, insert_sql, -1, &s->insert, NULL) != SQLITE_OK) ||
        sqlite3_prepare_v2(s->db, get_sql, -1, &s->get, NULL) != SQLITE_OK) {
        emsg(msg, msg_size, path, "cannot prepare statements", sqlite3_errmsg(s->db));
        st = DCT_ERR_IO;
        goto fail;
    }
    *out = s;
    return DCT_OK;
fail:
    dct_evalstore_close(s);
    return st;
}

void dct_evalstore_close(dct_evalstore *store)
{
    if (!store) return;
    sqlite3_finalize(store->insert);
    sqlite3_finalize(store->get);
    if (store->db) sqlite3_close(store->db); // last connection: checkpoints the WAL into the database
    pthread_mutex_destroy(&store->lock);
    free(store->path);
    free(store);
}

static void bind_real(sqlite3_stmt *st, int i, double v)
{
    // SQLite turns NaN into NULL itself; say so explicitly.
    if (isnan(v))
        sqlite3_bind_null(st, i);
    else
        sqlite3_bind_double(st, i, v);
}

dct_status dct_evalstore_put(dct_evalstore *store, const char *problem, const char *stage, const dct_eval *e)
{
    if (!store || !store->insert || !e) return DCT_ERR_VALUE;
    if (!dct_search_label_ok(problem) || !dct_search_label_ok(stage)) {
        pthread_mutex_lock(&store->lock);
        set_err(store,
                "put: problem \"%s\" / stage \"%s\": expected non-empty labels without '|' or control "
                "characters",
                problem ? problem : "(null)", stage ? stage : "(null)");
        pthread_mutex_unlock(&store->lock);
        return DCT_ERR_VALUE;
    }
    char hx0[17], hx1[17], key[512];
    bits_hex(e->x[0], hx0);
    bits_hex(e->x[1], hx1);
    make_key(key, sizeof key, problem, stage, hx0, hx1);
    pthread_mutex_lock(&store->lock);
    sqlite3_stmt *st = store->insert;
    int i = 1;
    sqlite3_bind_text(st, i++, key, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, i++, problem, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, i++, stage, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, i++, hx0, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, i++, hx1, -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, i++, e->x[0]);
    sqlite3_bind_double(st, i++, e->x[1]);
    bind_real(st, i++, e->hub_speed_std_rpm);
    sqlite3_bind_int64(st, i++, (sqlite3_int64)e->stick_slip_count);
    bind_real(st, i++, e->friction_loss_j);
    bind_real(st, i++, e->shift_time_s);
    bind_real(st, i++, e->cost);
    bind_real(st, i++, e->smooth_cost);
    bind_real(st, i++, e->g[0]);
    bind_real(st, i++, e->g[1]);
    sqlite3_bind_int(st, i++, e->feasible ? 1 : 0);
    sqlite3_bind_int(st, i++, (int)e->status);
    sqlite3_bind_text(st, i++, dct_status_name(e->status), -1, SQLITE_STATIC);
    sqlite3_bind_text(st, i++, e->reason, -1, SQLITE_TRANSIENT);
    bind_real(st, i++, e->wall_s);
    // Autocommit: this one statement is one transaction, durable when step returns.
    int rc = sqlite3_step(st);
    dct_status out = DCT_OK;
    if (rc != SQLITE_DONE) {
        set_err(store, "put %s: %s", key, sqlite3_errmsg(store->db));
        out = DCT_ERR_IO;
    }
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    pthread_mutex_unlock(&store->lock);
    if (out == DCT_OK && store->put_hook) {
        store->put_hook(store->put_user, problem, stage, e);
    }
    return out;
}

void dct_evalstore_set_put_hook(dct_evalstore *store, dct_evalstore_put_hook hook, void *user)
{
    store->put_hook = hook;
    store->put_user = user;
}

static double col_real(sqlite3_stmt *st, int i)
{
    return sqlite3_column_type(st, i) == SQLITE_NULL ? NAN : sqlite3_column_double(st, i);
}

/// Row of COLUMNS into a record; false if the x bits are not 16 hex digits.
static bool read_row(sqlite3_stmt *st, dct_eval *e)
{
    memset(e, 0, sizeof *e);
    if (!hex_bits((const char *)sqlite3_column_text(st, 3), &e->x[0]) ||
        !hex_bits((const char *)sqlite3_column_text(st, 4), &e->x[1]))
        return false;
    e->hub_speed_std_rpm = col_real(st, 7);
    sqlite3_int64 n = sqlite3_column_int64(st, 8);
    e->stick_slip_count = n < 0 ? 0u : (unsigned)n;
    e->friction_loss_j = col_real(st, 9);
    e->shift_time_s = col_real(st, 10);
    e->cost = col_real(st, 11);
    e->smooth_cost = col_real(st, 12);
    e->g[0] = col_real(st, 13);
    e->g[1] = col_real(st, 14);
    e->feasible = sqlite3_column_int(st, 15) != 0;
    e->status = (dct_status)sqlite3_column_int(st, 16);
    const unsigned char *r = sqlite3_column_text(st, 18);
    snprintf(e->reason, sizeof e->reason, "%s", r ? (const char *)r : "");
    e->wall_s = col_real(st, 19);
    return true;
}

dct_status dct_evalstore_get(dct_evalstore *store, const char *problem, const char *stage,
                             const double x[DCT_SEARCH_DIM], dct_eval *out, bool *found)
{
    *found = false;
    if (!store || !dct_search_label_ok(problem) || !dct_search_label_ok(stage)) return DCT_ERR_VALUE;
    char hx0[17], hx1[17], key[512];
    bits_hex(x[0], hx0);
    bits_hex(x[1], hx1);
    make_key(key, sizeof key, problem, stage, hx0, hx1);
    pthread_mutex_lock(&store->lock);
    sqlite3_stmt *st = store->get;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(st);
    dct_status res = DCT_OK;
    if (rc == SQLITE_ROW) {
        if (read_row(st, out))
            *found = true;
        else {
            set_err(store, "get %s: corrupt x bits", key);
            res = DCT_ERR_PARSE;
        }
    } else if (rc != SQLITE_DONE) {
        set_err(store, "get %s: %s", key, sqlite3_errmsg(store->db));
        res = DCT_ERR_IO;
    }
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    pthread_mutex_unlock(&store->lock);
    return res;
}

dct_status dct_evalstore_read_all(dct_evalstore *store, const char *problem, const char *stage, dct_eval **records,
                                  size_t *count)
{
    *records = NULL;
    *count = 0;
    if (!store || !dct_search_label_ok(problem) || !dct_search_label_ok(stage)) return DCT_ERR_VALUE;
    pthread_mutex_lock(&store->lock);
    sqlite3_stmt *st = NULL;
    dct_status res = DCT_OK;
    dct_eval *arr = NULL;
    size_t n = 0, cap = 0;
    // One read transaction: a consistent snapshot even while other threads write.
    if (sqlite3_prepare_v2(store->db, all_sql, -1, &st, NULL) != SQLITE_OK) {
        set_err(store, "read %s|%s: %s", problem, stage, sqlite3_errmsg(store->db));
        res = DCT_ERR_IO;
        goto done;
    }
    sqlite3_bind_text(st, 1, problem, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, stage, -1, SQLITE_TRANSIENT);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        dct_eval *na = dct_grow(arr, &cap, n + 1, sizeof *arr, 64);
        if (!na) {
            res = DCT_ERR_NOMEM;
            goto done;
        }
        arr = na;
        if (!read_row(st, &arr[n])) {
            set_err(store, "read %s|%s: corrupt x bits in row %zu", problem, stage, n);
            res = DCT_ERR_PARSE;
            goto done;
        }
        ++n;
    }
    if (rc != SQLITE_DONE) {
        set_err(store, "read %s|%s: %s", problem, stage, sqlite3_errmsg(store->db));
        res = DCT_ERR_IO;
    }
done:
    sqlite3_finalize(st);
    pthread_mutex_unlock(&store->lock);
    if (res != DCT_OK) {
        free(arr);
        return res;
    }
    *records = arr;
    *count = n;
    return DCT_OK;
}

dct_status dct_evalstore_count(dct_evalstore *store, const char *problem, const char *stage, size_t *count)
{
    *count = 0;
    if (!store || (problem && (!dct_search_label_ok(problem) || !dct_search_label_ok(stage)))) return DCT_ERR_VALUE;
    pthread_mutex_lock(&store->lock);
    sqlite3_stmt *st = NULL;
    dct_status res = DCT_OK;
    const char *sql =
        problem ? "SELECT count(*) FROM evals WHERE problem = ? AND stage = ?" : "SELECT count(*) FROM evals";
    if (sqlite3_prepare_v2(store->db, sql, -1, &st, NULL) != SQLITE_OK) {
        set_err(store, "count: %s", sqlite3_errmsg(store->db));
        res = DCT_ERR_IO;
    } else {
        if (problem) {
            sqlite3_bind_text(st, 1, problem, -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 2, stage, -1, SQLITE_TRANSIENT);
        }
        if (sqlite3_step(st) == SQLITE_ROW)
            *count = (size_t)sqlite3_column_int64(st, 0);
        else {
            set_err(store, "count: %s", sqlite3_errmsg(store->db));
            res = DCT_ERR_IO;
        }
    }
    sqlite3_finalize(st);
    pthread_mutex_unlock(&store->lock);
    return res;
}

dct_status dct_evalstore_load(dct_evalstore *store, const char *problem, const char *stage, dct_search_cache *cache,
                              bool skip_failed, size_t *loaded)
{
    if (loaded) *loaded = 0;
    if (!cache) return DCT_ERR_VALUE;
    dct_eval *recs = NULL;
    size_t n = 0, k = 0;
    dct_status st = dct_evalstore_read_all(store, problem, stage, &recs, &n);
    for (size_t i = 0; i < n && st == DCT_OK; ++i) {
        if (skip_failed && recs[i].status != DCT_OK) continue;
        st = dct_search_cache_preload(cache, &recs[i]);
        if (st == DCT_OK) ++k;
    }
    free(recs);
    if (loaded) *loaded = k;
    return st;
}
