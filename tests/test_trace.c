// SPDX-License-Identifier: MIT
/// Trace buffer and atomic CSV writer.
#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/trace.h"

static char tmpdir[256];

static void make_tmpdir(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dctcal_test_trace.XXXXXX");
    if (mkdtemp(tmpdir) == NULL) {
        perror("mkdtemp");
        exit(2);
    }
}

/// Number of directory entries other than . and .. (leftover temporaries show here).
static int dir_entries(const char *dir)
{
    DIR *d = opendir(dir);
    if (d == NULL) {
        return -1;
    }
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) {
            ++n;
        }
    }
    closedir(d);
    return n;
}

static char *read_all(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    size_t got;
    while (buf != NULL && (got = fread(buf + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (cap - len - 1 == 0) {
            char *nb = realloc(buf, cap * 2);
            if (nb == NULL) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    fclose(f);
    if (buf != NULL) {
        buf[len] = '\0';
    }
    return buf;
}

static void trace_should_grow_beyond_capacity_and_keep_values(void)
{
    const char *names[] = {"time_s", "even_hub_speed_rpm", "even_state"};
    dct_trace *tr = dct_trace_create(3, names, 2);
    CHECK(tr != NULL);
    if (tr == NULL) {
        return;
    }
    names[0] = "overwritten"; /* names are copied */
    CHECK(strcmp(tr->names[0], "time_s") == 0);
    size_t first_capacity = tr->capacity;
    const size_t n = 1000;
    int appended = 1;
    for (size_t i = 0; i < n; ++i) {
        double row[3] = {(double)i * 2.385e-4, 1500.0 + 0.731 * (double)i, (double)(i % 3)};
        appended &= dct_trace_append(tr, row) == DCT_OK;
    }
    CHECK(appended);
    CHECK(tr->row_count == n);
    CHECK(tr->capacity >= n);
    CHECK(tr->capacity > first_capacity);
    int ok = 1;
    for (size_t i = 0; i < n; ++i) {
        ok &= dct_trace_at(tr, i, 0) == (double)i * 2.385e-4;
        ok &= dct_trace_at(tr, i, 1) == 1500.0 + 0.731 * (double)i;
        ok &= dct_trace_at(tr, i, 2) == (double)(i % 3);
    }
    CHECK(ok);
    CHECK(dct_trace_column(tr, "time_s") == 0);
    CHECK(dct_trace_column(tr, "even_state") == 2);
    CHECK(dct_trace_column(tr, "even_hub_speed") == -1); /* exact match only */
    CHECK(dct_trace_column(tr, "missing") == -1);
    CHECK(dct_trace_column(tr, NULL) == -1);
    dct_trace_destroy(tr);
    dct_trace_destroy(NULL);
}

/// Parses the CSV written by dct_trace_write_csv (unquoted header, numeric rows).
static void trace_should_round_trip_through_csv(void)
{
    const char *names[] = {"time_s", "odd_hub_speed_rpm", "even_torque_nm"};
    dct_trace *tr = dct_trace_create(3, names, 0);
    const size_t n = 257;
    for (size_t i = 0; i < n; ++i) {
        double t = (double)i * 2e-4;
        double row[3] = {t, 2385.123456789 * sin(31.7 * t) + 1e-7 * (double)i,
                         -1.234567891e-5 * exp(3.1 * t) * (i % 2 ? 1e8 : 1.0)};
        dct_trace_append(tr, row);
    }
    char path[512];
    snprintf(path, sizeof path, "%s/trace.csv", tmpdir);
    CHECK(dct_trace_write_csv(tr, path) == DCT_OK);
    CHECK(dir_entries(tmpdir) == 1); /* no temporary left */
    struct stat st;
    CHECK(stat(path, &st) == 0 && (st.st_mode & 0777) == 0644);

    char *text = read_all(path);
    CHECK(text != NULL);
    if (text != NULL) {
        char *line_end = strchr(text, '\n');
        CHECK(line_end != NULL);
        if (line_end != NULL) {
            *line_end = '\0';
            CHECK(strcmp(text, "time_s,odd_hub_speed_rpm,even_torque_nm") == 0);
            char *p = line_end + 1;
            size_t rows = 0;
            double worst = 0.0;
            int shape_ok = 1;
            while (*p != '\0') {
                for (size_t c = 0; c < 3; ++c) {
                    char *end;
                    double v = strtod(p, &end);
                    shape_ok &= end != p;
                    char expected_sep = c < 2 ? ',' : '\n';
                    shape_ok &= *end == expected_sep;
                    if (rows < n) {
                        double ref = dct_trace_at(tr, rows, c);
                        double err = fabs(v - ref) / (fabs(ref) > 1e-300 ? fabs(ref) : 1.0);
                        worst = err > worst ? err : worst;
                    }
                    p = *end != '\0' ? end + 1 : end;
                }
                ++rows;
            }
            CHECK(shape_ok);
            CHECK(rows == n);
            /* %.9g keeps 9 significant digits: the relative rounding error is at most
               half a unit in the 9th digit, 5e-9 (leading digit 1), ~5e-10 (digit 9). */
            CHECK(worst <= 5e-9);
            CHECK(worst > 0.0); /* the data really have more than 9 digits */
        }
        free(text);
    }
    dct_trace_destroy(tr);
    unlink(path);
}

static void trace_should_fail_with_io_error_for_missing_directory(void)
{
    const char *names[] = {"time_s"};
    dct_trace *tr = dct_trace_create(1, names, 4);
    double row[1] = {0.125};
    dct_trace_append(tr, row);
    char path[512];
    snprintf(path, sizeof path, "%s/no_such_dir/trace.csv", tmpdir);
    CHECK(dct_trace_write_csv(tr, path) == DCT_ERR_IO);
    CHECK(access(path, F_OK) != 0);
    CHECK(dir_entries(tmpdir) == 0);
    CHECK(dct_trace_write_csv(tr, "") == DCT_ERR_IO);
    dct_trace_destroy(tr);
}

/// The rename step fails (target is a directory): the temporary must be removed and
/// the existing target left as it was.
static void trace_should_remove_temporary_when_rename_fails(void)
{
    const char *names[] = {"time_s"};
    dct_trace *tr = dct_trace_create(1, names, 4);
    double row[1] = {0.5};
    dct_trace_append(tr, row);
    char path[512];
    snprintf(path, sizeof path, "%s/target.csv", tmpdir);
    CHECK(mkdir(path, 0755) == 0);
    CHECK(dct_trace_write_csv(tr, path) == DCT_ERR_IO);
    struct stat st;
    CHECK(stat(path, &st) == 0 && S_ISDIR(st.st_mode));
    CHECK(dir_entries(tmpdir) == 1); /* only the directory itself */
    rmdir(path);
    dct_trace_destroy(tr);
}

/// A write fails half-way (file size limit, as on a full disk): the old target must
/// survive byte for byte and no temporary may remain. This proves every write and
/// the flush are checked.
static void trace_should_not_damage_existing_target_when_a_write_fails(void)
{
    char path[512];
    snprintf(path, sizeof path, "%s/keep.csv", tmpdir);
    const char *old_text = "time_s\n0.25\n";
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    fputs(old_text, f);
    fclose(f);

    const char *names[] = {"time_s", "value"};
    dct_trace *tr = dct_trace_create(2, names, 0);
    for (int i = 0; i < 20000; ++i) {
        double row[2] = {i * 1e-4, 1234.56789 + i};
        dct_trace_append(tr, row);
    }
    struct rlimit old_limit, small;
    CHECK(getrlimit(RLIMIT_FSIZE, &old_limit) == 0);
    small = old_limit;
    small.rlim_cur = 4096; /* far smaller than the ~400 kB the trace needs */
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    CHECK(setrlimit(RLIMIT_FSIZE, &small) == 0);
    dct_status st = dct_trace_write_csv(tr, path);
    CHECK(setrlimit(RLIMIT_FSIZE, &old_limit) == 0);
    signal(SIGXFSZ, old_handler);

    CHECK(st == DCT_ERR_IO);
    char *text = read_all(path);
    CHECK(text != NULL && strcmp(text, old_text) == 0);
    free(text);
    CHECK(dir_entries(tmpdir) == 1);

    /* With the limit lifted the same call replaces the target. */
    CHECK(dct_trace_write_csv(tr, path) == DCT_OK);
    text = read_all(path);
    CHECK(text != NULL && strncmp(text, "time_s,value\n0,1234.56789\n", 26) == 0);
    free(text);
    CHECK(dir_entries(tmpdir) == 1);
    unlink(path);
    dct_trace_destroy(tr);
}

int main(void)
{
    make_tmpdir();
    trace_should_grow_beyond_capacity_and_keep_values();
    trace_should_round_trip_through_csv();
    trace_should_fail_with_io_error_for_missing_directory();
    trace_should_remove_temporary_when_rename_fails();
    trace_should_not_damage_existing_target_when_a_write_fails();
    rmdir(tmpdir);
    return check_report("test_trace");
}
