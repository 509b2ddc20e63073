// SPDX-License-Identifier: MIT
/// Persistent evaluation store: bit-exact round trip, concurrent writers, a writer
/// killed with SIGKILL, resume without re-evaluation, every error path.
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <sqlite3.h>

#include "check.h"
#include "dctcal/evalstore.h"
#include "dctcal/search.h"

static char tmpdir[64];

static void path_in_tmp(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", tmpdir, name);
}

static void remove_db(const char *path)
{
    char p[600];
    unlink(path);
    snprintf(p, sizeof p, "%s-wal", path);
    unlink(p);
    snprintf(p, sizeof p, "%s-shm", path);
    unlink(p);
}

static double frac(double v)
{
    return v - floor(v);
}

/// Record i of the synthetic sequence: high-entropy values, failures, NaN metrics.
static void expected_record(unsigned i, dct_eval *e)
{
    memset(e, 0, sizeof *e);
    e->x[0] = 5.0 + 35.0 * frac(0.6180339887498949 * (i + 1));
    e->x[1] = 3.0 + 5.0 * frac(0.4142135623730951 * (i + 1));
    e->hub_speed_std_rpm = 12.385 + 1e-3 * i + 1.0 / 3.0;
    e->stick_slip_count = i % 5;
    e->friction_loss_j = 2385.123456789 * (1.0 + 1e-9 * i);
    e->shift_time_s = i % 11 == 5 ? NAN : 0.3 + 1e-4 * i;
    e->cost = exp(-0.001 * i) * M_PI;
    e->smooth_cost = e->cost + 1e-17 * i;
    e->g[0] = -12.5 + 1e-6 * i;
    e->g[1] = 0.1 * sin(i);
    e->feasible = e->g[1] <= 0.0;
    e->status = DCT_OK;
    e->wall_s = 0.05 + 1e-5 * i;
    if (i % 7 == 3) {
        e->status = DCT_ERR_SOLVER;
        e->feasible = false;
        snprintf(e->reason, sizeof e->reason, "CVODE: mxstep reached at t = %.6f s (record %u)", 0.3 + 1e-3 * i, i);
    }
}

static double expected_record_cost0(void)
{
    dct_eval e;
    expected_record(0, &e);
    return e.cost;
}

static bool bits_equal(double a, double b)
{
    if (isnan(a) && isnan(b)) return true; // NaN is stored as NULL: the payload is not kept (documented)
    return memcmp(&a, &b, sizeof a) == 0;
}

static bool records_equal(const dct_eval *a, const dct_eval *b)
{
    return bits_equal(a->x[0], b->x[0]) && bits_equal(a->x[1], b->x[1]) &&
           bits_equal(a->hub_speed_std_rpm, b->hub_speed_std_rpm) && a->stick_slip_count == b->stick_slip_count &&
           bits_equal(a->friction_loss_j, b->friction_loss_j) && bits_equal(a->shift_time_s, b->shift_time_s) &&
           bits_equal(a->cost, b->cost) && bits_equal(a->smooth_cost, b->smooth_cost) && bits_equal(a->g[0], b->g[0]) &&
           bits_equal(a->g[1], b->g[1]) && a->feasible == b->feasible && a->status == b->status &&
           bits_equal(a->wall_s, b->wall_s) && strcmp(a->reason, b->reason) == 0;
}

static dct_evalstore *open_store(const char *path, bool durable)
{
    dct_evalstore_def d = dct_evalstore_def_default();
    d.durable = durable;
    dct_evalstore *s = NULL;
    char msg[512];
    dct_status st = dct_evalstore_open(path, &d, &s, msg, sizeof msg);
    if (st != DCT_OK) fprintf(stderr, "open %s: %s\n", path, msg);
    return s;
}

static void store_should_round_trip_records_bit_exactly(void)
{
    char path[512];
    path_in_tmp(path, sizeof path, "roundtrip.sqlite");
    dct_evalstore *s = open_store(path, true);
    CHECK(s != NULL);
    const unsigned n = 300;
    for (unsigned i = 0; i < n; ++i) {
        dct_eval e;
        expected_record(i, &e);
        CHECK(dct_evalstore_put(s, "sedan_dct6", "early", &e) == DCT_OK);
    }
    // -0.0 in x is a distinct key and comes back as -0.0 (x is read from its hex bits).
    dct_eval z;
    expected_record(0, &z);
    z.x[0] = -0.0;
    CHECK(dct_evalstore_put(s, "sedan_dct6", "signed_zero", &z) == DCT_OK);
    z.x[0] = 0.0;
    z.cost = 7.0;
    CHECK(dct_evalstore_put(s, "sedan_dct6", "signed_zero", &z) == DCT_OK);
    // Another stage does not mix in.
    CHECK(dct_evalstore_put(s, "sedan_dct6", "final", &z) == DCT_OK);
    dct_evalstore_close(s);

    s = open_store(path, true);
    CHECK(s != NULL);
    dct_eval *recs = NULL;
    size_t count = 0;
    CHECK(dct_evalstore_read_all(s, "sedan_dct6", "early", &recs, &count) == DCT_OK);
    CHECK(count == n);
    size_t mismatches = 0, nan_seen = 0, failed_seen = 0;
    for (unsigned i = 0; i < count && i < n; ++i) {
        dct_eval e;
        expected_record(i, &e);
        mismatches += !records_equal(&e, &recs[i]);
        nan_seen += isnan(recs[i].shift_time_s) ? 1u : 0u;
        failed_seen += recs[i].status != DCT_OK;
    }
    CHECK(mismatches == 0);
    CHECK(nan_seen > 0 && failed_seen > 0);
    free(recs);

    dct_eval got;
    bool found = false;
    dct_eval e17;
    expected_record(17, &e17);
    CHECK(dct_evalstore_get(s, "sedan_dct6", "early", e17.x, &got, &found) == DCT_OK && found);
    CHECK(records_equal(&got, &e17));
    double next[2] = {nextafter(e17.x[0], 100.0), e17.x[1]};
    CHECK(dct_evalstore_get(s, "sedan_dct6", "early", next, &got, &found) == DCT_OK && !found);
    double nz[2] = {-0.0, z.x[1]}, pz[2] = {0.0, z.x[1]};
    CHECK(dct_evalstore_get(s, "sedan_dct6", "signed_zero", nz, &got, &found) == DCT_OK && found);
    CHECK(signbit(got.x[0]) && got.cost == expected_record_cost0());
    CHECK(dct_evalstore_get(s, "sedan_dct6", "signed_zero", pz, &got, &found) == DCT_OK && found);
    CHECK(!signbit(got.x[0]) && got.cost == 7.0);
    size_t c = 0;
    CHECK(dct_evalstore_count(s, "sedan_dct6", "signed_zero", &c) == DCT_OK && c == 2);
    CHECK(dct_evalstore_count(s, NULL, NULL, &c) == DCT_OK && c == n + 3);
    // Replacing a record keeps one row per key.
    CHECK(dct_evalstore_put(s, "sedan_dct6", "early", &e17) == DCT_OK);
    CHECK(dct_evalstore_count(s, "sedan_dct6", "early", &c) == DCT_OK && c == n);
    dct_evalstore_close(s);
    dct_evalstore_close(NULL);
    remove_db(path);
}

typedef struct writer_arg {
    dct_evalstore *store;
    unsigned thread, count;
    unsigned failures;
} writer_arg;

static void *writer(void *varg)
{
    writer_arg *a = varg;
    char stage[32];
    snprintf(stage, sizeof stage, "thread%u", a->thread);
    for (unsigned i = 0; i < a->count; ++i) {
        dct_eval e;
        expected_record(i, &e);
        a->failures += dct_evalstore_put(a->store, "concurrent", stage, &e) != DCT_OK;
    }
    return NULL;
}

static void store_should_accept_concurrent_writers(void)
{
    char path[512];
    path_in_tmp(path, sizeof path, "threads.sqlite");
    dct_evalstore *s = open_store(path, false);
    CHECK(s != NULL);
    enum {
        THREADS = 4,
        PER = 150
    };
    pthread_t t[THREADS];
    writer_arg args[THREADS];
    for (unsigned i = 0; i < THREADS; ++i) {
        args[i] = (writer_arg){.store = s, .thread = i, .count = PER};
        CHECK(pthread_create(&t[i], NULL, writer, &args[i]) == 0);
    }
    for (unsigned i = 0; i < THREADS; ++i) {
        pthread_join(t[i], NULL);
        CHECK(args[i].failures == 0);
    }
    size_t c = 0;
    CHECK(dct_evalstore_count(s, NULL, NULL, &c) == DCT_OK && c == THREADS * PER);
    for (unsigned i = 0; i < THREADS; ++i) {
        char stage[32];
        snprintf(stage, sizeof stage, "thread%u", i);
        dct_eval *recs = NULL;
        size_t n = 0;
        CHECK(dct_evalstore_read_all(s, "concurrent", stage, &recs, &n) == DCT_OK && n == PER);
        size_t bad = 0;
        for (unsigned k = 0; k < n; ++k) {
            dct_eval e;
            expected_record(k, &e);
            bad += !records_equal(&e, &recs[k]);
        }
        CHECK(bad == 0);
        free(recs);
    }
    dct_evalstore_close(s);
    remove_db(path);
}

/// Child: write records 0, 1, 2, ... until killed; signals the parent after the first.
static void child_writer(const char *path, bool durable, int ready_fd)
{
    dct_evalstore *s = open_store(path, durable);
    if (!s) _exit(2);
    for (unsigned i = 0; i < 2000000; ++i) {
        dct_eval e;
        expected_record(i, &e);
        if (dct_evalstore_put(s, "killed", "stage", &e) != DCT_OK) _exit(3);
        if (i == 0) {
            char b = 1;
            if (write(ready_fd, &b, 1) != 1) _exit(4);
        }
    }
    _exit(0);
}

static void killed_writer_should_leave_only_complete_records(void)
{
    // Delays from a fixed-seed generator: reproducible test, varied kill moments.
    uint64_t rng = 0x2385u;
    for (int round = 0; round < 6; ++round) {
        bool durable = round % 2 == 0;
        char path[512], name[64];
        snprintf(name, sizeof name, "killed%d.sqlite", round);
        path_in_tmp(path, sizeof path, name);
        int fds[2];
        CHECK(pipe(fds) == 0);
        fflush(NULL);
        pid_t pid = fork();
        CHECK(pid >= 0);
        if (pid == 0) {
            close(fds[0]);
            child_writer(path, durable, fds[1]);
        }
        close(fds[1]);
        char b = 0;
        CHECK(read(fds[0], &b, 1) == 1); // the child has committed record 0
        close(fds[0]);
        rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
        long delay_us = 5000 + (long)((rng >> 33) % 60000); // 5 .. 65 ms
        struct timespec ts = {0, delay_us * 1000};
        nanosleep(&ts, NULL);
        CHECK(kill(pid, SIGKILL) == 0);
        int wst = 0;
        CHECK(waitpid(pid, &wst, 0) == pid);
        CHECK(WIFSIGNALED(wst) && WTERMSIG(wst) == SIGKILL);

        // SQLite's own check first, on a raw connection.
        sqlite3 *db = NULL;
        CHECK(sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK);
        sqlite3_stmt *st = NULL;
        CHECK(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL) == SQLITE_OK);
        CHECK(sqlite3_step(st) == SQLITE_ROW);
        CHECK(strcmp((const char *)sqlite3_column_text(st, 0), "ok") == 0);
        sqlite3_finalize(st);
        sqlite3_close(db);

        dct_evalstore *s = open_store(path, true);
        CHECK(s != NULL);
        dct_eval *recs = NULL;
        size_t n = 0;
        CHECK(dct_evalstore_read_all(s, "killed", "stage", &recs, &n) == DCT_OK);
        // Sequential writer: the committed records are exactly 0 .. n-1, each complete.
        size_t bad = 0;
        for (unsigned i = 0; i < n; ++i) {
            dct_eval e;
            expected_record(i, &e);
            bad += !records_equal(&e, &recs[i]);
        }
        CHECK(n >= 1 && bad == 0);
        printf("  SIGKILL after %5.1f ms (%s): %zu complete records, 0 partial, integrity ok\n",
               (double)delay_us / 1000.0, durable ? "synchronous=FULL" : "synchronous=NORMAL", n);
        free(recs);
        // The store is writable again after the crash.
        dct_eval e;
        expected_record((unsigned)n, &e);
        CHECK(dct_evalstore_put(s, "killed", "stage", &e) == DCT_OK);
        dct_evalstore_close(s);
        remove_db(path);
    }
}

typedef struct counting {
    unsigned calls;
} counting;

static dct_status bowl_objective(void *vctx, const double x[2], dct_eval *out)
{
    counting *c = vctx;
    ++c->calls;
    double a = (x[0] - 23.7) / 40.0, b = (x[1] - 5.13) / 5.0;
    out->cost = out->smooth_cost = a * a + b * b;
    out->friction_loss_j = 10.0 * (x[0] + 4.0 * x[1]);
    out->shift_time_s = 6.0 / x[0];
    out->g[0] = out->friction_loss_j - 380.0;
    out->g[1] = out->shift_time_s - 0.45;
    if (x[0] > 36.0) {
        snprintf(out->reason, sizeof out->reason, "synthetic solver failure");
        return DCT_ERR_SOLVER;
    }
    return DCT_OK;
}

static bool same_trials(const dct_search_result *a, const dct_search_result *b)
{
    if (a->n_trials != b->n_trials) return false;
    for (size_t i = 0; i < a->n_trials; ++i)
        if (memcmp(a->trials[i].eval.x, b->trials[i].eval.x, sizeof a->trials[i].eval.x) != 0) return false;
    return true;
}

static void resume_should_prefill_the_cache(void)
{
    char path[512];
    path_in_tmp(path, sizeof path, "resume.sqlite");
    counting cnt = {0};
    dct_search_problem p = dct_search_problem_default();
    p.name = "sedan_dct6";
    p.stage = "metaphase";
    p.lower[0] = 5.0;
    p.upper[0] = 40.0;
    p.lower[1] = 3.0;
    p.upper[1] = 8.0;
    p.constraint_scale[0] = 380.0;
    p.constraint_scale[1] = 0.45;
    p.objective = bowl_objective;
    p.ctx = &cnt;
    const char *methods[] = {"nlopt", "nlopt:GN_CRS2_LM", "ipopt", "grid"};
    for (size_t m = 0; m < sizeof methods / sizeof methods[0]; ++m) {
        remove_db(path);
        dct_search_def d = dct_search_def_default();
        snprintf(d.method, sizeof d.method, "%s", methods[m]);
        d.stop.max_evals = 1000;
        dct_evalstore *s = open_store(path, false);
        CHECK(s != NULL);
        dct_search_result first, again;
        cnt.calls = 0;
        CHECK(dct_search_run(&p, &d, NULL, s, &first) == DCT_OK);
        CHECK(first.n_store_errors == 0 && first.n_evals == cnt.calls && first.n_evals > 0);
        dct_evalstore_close(s);

        // New process in spirit: fresh cache, reopened store, --resume.
        s = open_store(path, false);
        dct_search_cache *c = dct_search_cache_create(0);
        size_t loaded = 0;
        CHECK(dct_evalstore_load(s, p.name, p.stage, c, false, &loaded) == DCT_OK);
        CHECK(loaded == first.n_evals);
        CHECK(dct_search_cache_get_stats(c).preloaded == loaded);
        cnt.calls = 0;
        CHECK(dct_search_run(&p, &d, c, s, &again) == DCT_OK);
        printf("  resume %-18s first run %4zu evaluations, resumed run %zu evaluations / %zu cache hits\n", methods[m],
               first.n_evals, again.n_evals, again.n_cache_hits);
        CHECK(again.n_evals == 0 && cnt.calls == 0);
        CHECK(same_trials(&first, &again));
        CHECK(memcmp(first.best.x, again.best.x, sizeof first.best.x) == 0 && first.best.cost == again.best.cost);
        dct_search_result_clear(&first);
        dct_search_result_clear(&again);
        dct_search_cache_destroy(c);
        dct_evalstore_close(s);
    }

    // An interrupted grid (budget 100) resumed to the end: only the rest is evaluated.
    remove_db(path);
    dct_search_def d = dct_search_def_default();
    snprintf(d.method, sizeof d.method, "grid");
    d.stop.max_evals = 100;
    dct_evalstore *s = open_store(path, false);
    dct_search_result r;
    CHECK(dct_search_run(&p, &d, NULL, s, &r) == DCT_OK);
    CHECK(r.n_evals == 100 && r.stop_reason == DCT_SEARCH_STOP_BUDGET);
    dct_search_result_clear(&r);
    dct_search_cache *c = dct_search_cache_create(0);
    CHECK(dct_evalstore_load(s, p.name, p.stage, c, false, NULL) == DCT_OK);
    d.stop.max_evals = 1000;
    cnt.calls = 0;
    CHECK(dct_search_run(&p, &d, c, s, &r) == DCT_OK);
    CHECK(r.n_evals == 525 && r.n_cache_hits == 100 && cnt.calls == 525);
    size_t stored = 0;
    CHECK(dct_evalstore_count(s, p.name, p.stage, &stored) == DCT_OK && stored == 625);
    // Failed points (x0 > 36: 3 columns of 25) are re-evaluated only with skip_failed.
    size_t failed = r.n_failed;
    CHECK(failed == 75);
    dct_search_result_clear(&r);
    dct_search_cache_destroy(c);
    c = dct_search_cache_create(0);
    size_t loaded = 0;
    CHECK(dct_evalstore_load(s, p.name, p.stage, c, true, &loaded) == DCT_OK && loaded == 625 - failed);
    cnt.calls = 0;
    CHECK(dct_search_run(&p, &d, c, s, &r) == DCT_OK);
    CHECK(r.n_evals == failed && cnt.calls == failed);
    dct_search_result_clear(&r);
    dct_search_cache_destroy(c);
    // Another stage's records do not leak into this one.
    c = dct_search_cache_create(0);
    CHECK(dct_evalstore_load(s, p.name, "final", c, false, &loaded) == DCT_OK && loaded == 0);
    dct_search_cache_destroy(c);
    dct_evalstore_close(s);
    remove_db(path);
}

static void store_errors_should_be_values(void)
{
    char path[512], msg[512];
    dct_evalstore *s = NULL;
    // Not a database.
    path_in_tmp(path, sizeof path, "not_a_db.sqlite");
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
        fputs("this is a text file, not SQLite\n", f);
        fclose(f);
    }
    CHECK(dct_evalstore_open(path, NULL, &s, msg, sizeof msg) == DCT_ERR_IO && s == NULL);
    CHECK_STR_CONTAINS(msg, "not_a_db.sqlite");
    CHECK_STR_CONTAINS(msg, "not a database");
    remove_db(path);
    // Another program's database: refused, and left as it was (no tables added, not put in WAL).
    path_in_tmp(path, sizeof path, "foreign.sqlite");
    sqlite3 *other = NULL;
    CHECK(sqlite3_open(path, &other) == SQLITE_OK);
    CHECK(sqlite3_exec(other, "CREATE TABLE users(id INTEGER)", NULL, NULL, NULL) == SQLITE_OK);
    sqlite3_close(other);
    CHECK(dct_evalstore_open(path, NULL, &s, msg, sizeof msg) == DCT_ERR_VALUE && s == NULL);
    CHECK_STR_CONTAINS(msg, "another program's table 'users'");
    CHECK(sqlite3_open(path, &other) == SQLITE_OK);
    sqlite3_stmt *q = NULL;
    CHECK(sqlite3_prepare_v2(other, "SELECT count(*) FROM sqlite_master", -1, &q, NULL) == SQLITE_OK);
    CHECK(sqlite3_step(q) == SQLITE_ROW && sqlite3_column_int(q, 0) == 1);
    sqlite3_finalize(q);
    CHECK(sqlite3_prepare_v2(other, "PRAGMA journal_mode", -1, &q, NULL) == SQLITE_OK);
    CHECK(sqlite3_step(q) == SQLITE_ROW && strcmp((const char *)sqlite3_column_text(q, 0), "delete") == 0);
    sqlite3_finalize(q);
    sqlite3_close(other);
    remove_db(path);
    // Missing folder.
    path_in_tmp(path, sizeof path, "no/such/dir/store.sqlite");
    CHECK(dct_evalstore_open(path, NULL, &s, msg, sizeof msg) == DCT_ERR_IO && s == NULL);
    CHECK_STR_CONTAINS(msg, "cannot open");
    // Schema version from the future.
    path_in_tmp(path, sizeof path, "future.sqlite");
    s = open_store(path, false);
    CHECK(s != NULL);
    dct_evalstore_close(s);
    sqlite3 *db = NULL;
    CHECK(sqlite3_open(path, &db) == SQLITE_OK);
    CHECK(sqlite3_exec(db, "UPDATE meta SET value = '99' WHERE name = 'schema_version'", NULL, NULL, NULL) ==
          SQLITE_OK);
    sqlite3_close(db);
    CHECK(dct_evalstore_open(path, NULL, &s, msg, sizeof msg) == DCT_ERR_VALUE && s == NULL);
    CHECK_STR_CONTAINS(msg, "schema_version");
    remove_db(path);
    // Bad labels.
    path_in_tmp(path, sizeof path, "labels.sqlite");
    s = open_store(path, false);
    dct_eval e;
    expected_record(1, &e);
    CHECK(dct_evalstore_put(s, "a|b", "early", &e) == DCT_ERR_VALUE);
    CHECK(dct_evalstore_put(s, "sedan", "", &e) == DCT_ERR_VALUE);
    CHECK(dct_evalstore_put(s, "sedan", "ear\nly", &e) == DCT_ERR_VALUE);
    char buf[256];
    CHECK_STR_CONTAINS(dct_evalstore_last_error(s, buf, sizeof buf), "ear");
    CHECK(dct_evalstore_put(s, "sedan", "early", &e) == DCT_OK);
    dct_evalstore_close(s);
    // A read-only store refuses writes; a run using it stops at the first store error.
    dct_evalstore_def ro = dct_evalstore_def_default();
    ro.read_only = true;
    CHECK(dct_evalstore_open(path, &ro, &s, msg, sizeof msg) == DCT_OK && s != NULL);
    CHECK(dct_evalstore_put(s, "sedan", "early", &e) != DCT_OK);
    counting cnt = {0};
    dct_search_problem p = dct_search_problem_default();
    p.objective = bowl_objective;
    p.ctx = &cnt;
    p.lower[0] = 5.0;
    p.upper[0] = 40.0;
    p.lower[1] = 3.0;
    p.upper[1] = 8.0;
    dct_search_def d = dct_search_def_default();
    snprintf(d.method, sizeof d.method, "grid");
    d.grid_n = d.grid_m = 4;
    dct_search_result r;
    CHECK(dct_search_run(&p, &d, NULL, s, &r) == DCT_ERR_IO);
    CHECK(r.n_evals == 1 && r.n_store_errors == 1 && r.stop_reason == DCT_SEARCH_STOP_ERROR);
    dct_search_result_clear(&r);
    dct_evalstore_close(s);
    remove_db(path);
}

int main(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dctcal_evalstore_XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    store_should_round_trip_records_bit_exactly();
    store_should_accept_concurrent_writers();
    killed_writer_should_leave_only_complete_records();
    resume_should_prefill_the_cache();
    store_errors_should_be_values();
    rmdir(tmpdir);
    return check_report("test_evalstore");
}
