// SPDX-License-Identifier: MIT
// Problem-file loader (problem.h, docs/problem-format.md): the entry point that reads the
// file and runs the passes (problem_impl.h says what each one does), and its free.
#include "dctcal/problem.h"

#include <assert.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/grow.h"
#include "problem/problem_impl.h"

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d != NULL) {
        memcpy(d, s, n);
    }
    return d;
}

static dct_status read_file(const char *path, unsigned char **buf_out, size_t *len_out, dct_problem_error *err)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int e = errno;
        return dct_problem_set_error(err, DCT_ERR_IO, path, 0, "cannot open: %s: expected a readable problem file",
                                     strerror(e));
    }
    size_t cap = 0, len = 0;
    unsigned char *buf = NULL;
    for (;;) {
        if (len == cap) {
            if (cap > (size_t)PROBLEM_MAX_FILE_BYTES) {
                free(buf);
                fclose(f);
                return dct_problem_set_error(err, DCT_ERR_PARSE, path, 0,
                                             "file is larger than %d bytes: expected a problem file",
                                             PROBLEM_MAX_FILE_BYTES);
            }
            unsigned char *b = dct_grow(buf, &cap, len + 1, 1, 16384); // the first read takes 16 kB
            if (b == NULL) {
                free(buf);
                fclose(f);
                return dct_problem_set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory reading the file");
            }
            buf = b;
        }
        size_t n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0) {
            break;
        }
    }
    bool failed = ferror(f) != 0;
    int e = errno;
    fclose(f);
    if (failed) {
        free(buf);
        return dct_problem_set_error(err, DCT_ERR_IO, path, 0, "read error: %s: expected a readable problem file",
                                     strerror(e));
    }
    if (len > (size_t)PROBLEM_MAX_FILE_BYTES) {
        free(buf);
        return dct_problem_set_error(err, DCT_ERR_PARSE, path, 0,
                                     "file is larger than %d bytes: expected a problem file", PROBLEM_MAX_FILE_BYTES);
    }
    *buf_out = buf;
    *len_out = len;
    return DCT_OK;
}

dct_status dct_problem_load(const char *path, dct_problem **out, dct_problem_error *err)
{
    assert(path != NULL && out != NULL);
    dct_problem_error scratch;
    if (err == NULL) {
        err = &scratch;
    }
    *out = NULL;
    err->message[0] = '\0';

    unsigned char *buf = NULL;
    size_t len = 0;
    dct_status st = read_file(path, &buf, &len, err);
    if (st != DCT_OK) {
        return st;
    }
    key_map km = {0};
    dct_problem *p = NULL;
    dct_problem_effects_schema_init();
    st = dct_problem_prepass(path, buf, len, &km, err);
    if (st == DCT_OK) {
        st = dct_problem_cyaml_load(path, buf, len, &km, &p, err);
    }
    if (st == DCT_OK) {
        p->source_bytes = buf;
        p->source_length = len;
        buf = NULL;
    }
    free(buf);
    if (st == DCT_OK) {
        p->source_path = dup_string(path);
        if (p->source_path == NULL) {
            st = dct_problem_set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory");
        }
    }
    if (st == DCT_OK) {
        dct_problem_apply_defaults(p, &km);
        st = dct_problem_validate(path, &km, err, p);
    }
    if (st == DCT_OK) {
        st = dct_problem_validate_effects(path, &km, err, p);
    }
    if (st == DCT_OK) {
        st = dct_problem_validate_vehicle_controller(path, &km, err, p);
    }
    if (st == DCT_OK) {
        // Kept for the messages of faults that only the model or the simulator can see.
        p->keys = malloc(sizeof *p->keys);
        if (p->keys == NULL) {
            st = dct_problem_set_error(err, DCT_ERR_NOMEM, path, 0, "out of memory");
        } else {
            p->keys->km = km;
            memset(&km, 0, sizeof km);
        }
    }
    dct_problem_key_map_free(&km);
    if (st != DCT_OK) {
        dct_problem_free(p);
        return st;
    }
    *out = p;
    return DCT_OK;
}

void dct_problem_free(dct_problem *problem)
{
    if (problem == NULL) {
        return;
    }
    free(problem->source_path); // not part of the schema, so libcyaml does not know it
    problem->source_path = NULL;
    free(problem->source_bytes);
    problem->source_bytes = NULL;
    if (problem->keys != NULL) {
        dct_problem_key_map_free(&problem->keys->km);
        free(problem->keys);
        problem->keys = NULL;
    }
    cyaml_free(&dct_problem_free_config, &dct_problem_schema, problem, 0);
}
