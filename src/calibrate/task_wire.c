// SPDX-License-Identifier: MIT
/// Task results and evaluation records as bytes (task_wire.h).
#include "calibrate/task_wire.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/// First bytes of every packed item: a tag, the format version and a byte-order probe.
#define WIRE_TAG_RESULT  0x44435452u // "DCTR"
#define WIRE_TAG_EVAL    0x44435445u // "DCTE"
#define WIRE_VERSION     1u
#define WIRE_ORDER_PROBE 0x01020304u

void dct_wire_buffer_free(dct_wire_buffer *b)
{
    if (b) {
        free(b->data);
        memset(b, 0, sizeof *b);
    }
}

static void put_bytes(dct_wire_buffer *b, const void *p, size_t n)
{
    if (b->nomem) return;
    if (b->size + n > b->capacity) {
        size_t cap = b->capacity ? b->capacity : 256;
        while (cap < b->size + n) cap *= 2;
        unsigned char *d = realloc(b->data, cap);
        if (!d) {
            b->nomem = true;
            return;
        }
        b->data = d;
        b->capacity = cap;
    }
    memcpy(b->data + b->size, p, n);
    b->size += n;
}

static void put_u32(dct_wire_buffer *b, uint32_t v)
{
    put_bytes(b, &v, sizeof v);
}
static void put_u64(dct_wire_buffer *b, uint64_t v)
{
    put_bytes(b, &v, sizeof v);
}
static void put_i32(dct_wire_buffer *b, int32_t v)
{
    put_bytes(b, &v, sizeof v);
}
static void put_f64(dct_wire_buffer *b, double v)
{
    put_bytes(b, &v, sizeof v);
}
static void put_bool(dct_wire_buffer *b, bool v)
{
    put_u32(b, v ? 1u : 0u);
}

/// A text as its length and bytes (at most max - 1 of them: the field it is read into).
static void put_text(dct_wire_buffer *b, const char *s, size_t max)
{
    size_t n = strnlen(s, max - 1);
    put_u32(b, (uint32_t)n);
    put_bytes(b, s, n);
}

static void put_header(dct_wire_buffer *b, uint32_t tag)
{
    put_u32(b, tag);
    put_u32(b, WIRE_VERSION);
    put_u32(b, WIRE_ORDER_PROBE);
    put_u32(b, (uint32_t)(sizeof(double) * 16 + sizeof(size_t)));
}

static void put_eval(dct_wire_buffer *b, const dct_eval *e)
{
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) put_f64(b, e->x[i]);
    put_f64(b, e->hub_speed_std_rpm);
    put_u32(b, e->stick_slip_count);
    put_f64(b, e->friction_loss_j);
    put_f64(b, e->shift_time_s);
    put_f64(b, e->cost);
    put_f64(b, e->smooth_cost);
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) put_f64(b, e->g[i]);
    put_bool(b, e->feasible);
    put_i32(b, (int32_t)e->status);
    put_f64(b, e->wall_s);
    put_text(b, e->reason, sizeof e->reason);
}

dct_status dct_wire_pack_result(dct_wire_buffer *b, const dct_calib_task *t)
{
    put_header(b, WIRE_TAG_RESULT);
    put_i32(b, (int32_t)t->status);
    put_text(b, t->message, sizeof t->message);
    const dct_search_result *r = &t->search;
    put_text(b, r->method, sizeof r->method);
    put_bool(b, r->found);
    put_bool(b, r->feasible);
    put_eval(b, &r->best);
    put_eval(b, &r->final);
    put_u64(b, r->n_evals);
    put_u64(b, r->n_cache_hits);
    put_u64(b, r->n_resumed);
    put_u64(b, r->n_failed);
    put_u64(b, r->n_store_errors);
    put_f64(b, r->wall_s);
    put_i32(b, (int32_t)r->stop_reason);
    put_text(b, r->method_status, sizeof r->method_status);
    put_u64(b, r->seed);
    put_u64(b, r->n_trials);
    for (size_t i = 0; i < r->n_trials; ++i) {
        put_eval(b, &r->trials[i].eval);
        put_bool(b, r->trials[i].cache_hit);
        put_i32(b, (int32_t)r->trials[i].phase);
    }
    put_eval(b, &t->full);
    put_bool(b, t->have_full);
    return b->nomem ? DCT_ERR_NOMEM : DCT_OK;
}

dct_status dct_wire_pack_eval(dct_wire_buffer *b, const char *label, const dct_eval *e)
{
    put_header(b, WIRE_TAG_EVAL);
    put_text(b, label, DCT_WIRE_LABEL_MAX);
    put_eval(b, e);
    return b->nomem ? DCT_ERR_NOMEM : DCT_OK;
}

dct_status dct_wire_pack_u64(dct_wire_buffer *b, unsigned long long v)
{
    put_u64(b, (uint64_t)v);
    return b->nomem ? DCT_ERR_NOMEM : DCT_OK;
}

/* ---- reading ---- */

typedef struct wire_reader {
    const unsigned char *data;
    size_t size, pos;
    bool bad; ///< truncated or foreign: every later read gives zeros
} wire_reader;

static void get_bytes(wire_reader *r, void *p, size_t n)
{
    if (r->bad || r->size - r->pos < n) {
        r->bad = true;
        memset(p, 0, n);
        return;
    }
    memcpy(p, r->data + r->pos, n);
    r->pos += n;
}

static uint32_t get_u32(wire_reader *r)
{
    uint32_t v;
    get_bytes(r, &v, sizeof v);
    return v;
}

static uint64_t get_u64(wire_reader *r)
{
    uint64_t v;
    get_bytes(r, &v, sizeof v);
    return v;
}

static int32_t get_i32(wire_reader *r)
{
    int32_t v;
    get_bytes(r, &v, sizeof v);
    return v;
}

static double get_f64(wire_reader *r)
{
    double v;
    get_bytes(r, &v, sizeof v);
    return v;
}

static bool get_bool(wire_reader *r)
{
    uint32_t v = get_u32(r);
    if (v > 1u) r->bad = true;
    return v == 1u;
}

static void get_text(wire_reader *r, char *out, size_t max)
{
    uint32_t n = get_u32(r);
    if (n >= max) {
        r->bad = true;
        n = 0;
    }
    get_bytes(r, out, n);
    out[r->bad ? 0 : n] = '\0';
}

static void get_header(wire_reader *r, uint32_t tag)
{
    if (get_u32(r) != tag || get_u32(r) != WIRE_VERSION || get_u32(r) != WIRE_ORDER_PROBE ||
        get_u32(r) != (uint32_t)(sizeof(double) * 16 + sizeof(size_t))) {
        r->bad = true;
    }
}

static void get_eval(wire_reader *r, dct_eval *e)
{
    memset(e, 0, sizeof *e); // padding too: a record read back compares equal byte for byte
    for (int i = 0; i < DCT_SEARCH_DIM; ++i) e->x[i] = get_f64(r);
    e->hub_speed_std_rpm = get_f64(r);
    e->stick_slip_count = get_u32(r);
    e->friction_loss_j = get_f64(r);
    e->shift_time_s = get_f64(r);
    e->cost = get_f64(r);
    e->smooth_cost = get_f64(r);
    for (int i = 0; i < DCT_SEARCH_CONSTRAINTS; ++i) e->g[i] = get_f64(r);
    e->feasible = get_bool(r);
    e->status = (dct_status)get_i32(r);
    e->wall_s = get_f64(r);
    get_text(r, e->reason, sizeof e->reason);
}

/// The search part of a result; the trials are allocated here (NULL when there are none).
static dct_status get_search(wire_reader *r, dct_search_result *s)
{
    get_text(r, s->method, sizeof s->method);
    s->found = get_bool(r);
    s->feasible = get_bool(r);
    get_eval(r, &s->best);
    get_eval(r, &s->final);
    s->n_evals = (size_t)get_u64(r);
    s->n_cache_hits = (size_t)get_u64(r);
    s->n_resumed = (size_t)get_u64(r);
    s->n_failed = (size_t)get_u64(r);
    s->n_store_errors = (size_t)get_u64(r);
    s->wall_s = get_f64(r);
    s->stop_reason = (dct_search_stop_reason)get_i32(r);
    get_text(r, s->method_status, sizeof s->method_status);
    s->seed = (unsigned long)get_u64(r);
    uint64_t n = get_u64(r);
    // A trial takes more than 64 bytes: a count the buffer cannot hold is a bad buffer.
    if (r->bad || n > (r->size - r->pos) / 64u) {
        r->bad = true;
        return DCT_ERR_VALUE;
    }
    if (n > 0) {
        s->trials = calloc((size_t)n, sizeof *s->trials);
        if (!s->trials) return DCT_ERR_NOMEM;
        s->n_trials = (size_t)n;
    }
    for (size_t i = 0; i < s->n_trials; ++i) {
        get_eval(r, &s->trials[i].eval);
        s->trials[i].cache_hit = get_bool(r);
        s->trials[i].phase = (dct_search_phase)get_i32(r);
    }
    return r->bad ? DCT_ERR_VALUE : DCT_OK;
}

dct_status dct_wire_unpack_result(const unsigned char *data, size_t size, dct_calib_task *t, size_t *used)
{
    wire_reader r = {data, size, 0, false};
    dct_search_result_clear(&t->search);
    get_header(&r, WIRE_TAG_RESULT);
    t->status = (dct_status)get_i32(&r);
    get_text(&r, t->message, sizeof t->message);
    dct_status st = r.bad ? DCT_ERR_VALUE : get_search(&r, &t->search);
    if (st == DCT_OK) {
        get_eval(&r, &t->full);
        t->have_full = get_bool(&r);
        st = r.bad ? DCT_ERR_VALUE : DCT_OK;
    }
    if (st != DCT_OK) {
        dct_search_result_clear(&t->search);
        return st;
    }
    *used = r.pos;
    return DCT_OK;
}

dct_status dct_wire_unpack_eval(const unsigned char *data, size_t size, char *label, size_t label_size, dct_eval *e,
                                size_t *used)
{
    wire_reader r = {data, size, 0, false};
    get_header(&r, WIRE_TAG_EVAL);
    get_text(&r, label, label_size);
    get_eval(&r, e);
    if (r.bad) return DCT_ERR_VALUE;
    *used = r.pos;
    return DCT_OK;
}

dct_status dct_wire_unpack_u64(const unsigned char *data, size_t size, unsigned long long *v, size_t *used)
{
    wire_reader r = {data, size, 0, false};
    *v = (unsigned long long)get_u64(&r);
    if (r.bad) return DCT_ERR_VALUE;
    *used = r.pos;
    return DCT_OK;
}
