// SPDX-License-Identifier: MIT
/// The bytes an MPI batch ships between ranks (src/calibrate/batch_mpi.c): a task's result
/// (what dct_calib_run_task produces and what a warm-started task reads) and one evaluation
/// record on its way to the master's store. Doubles travel as their IEEE-754 bits (NaN and
/// -0.0 included), so a result read back is bit-identical to the one written: the tables of
/// an MPI run are then those of one process. The ranks must share the byte order and type
/// sizes (one cluster of one architecture); a buffer from another is refused, never misread.
/// No MPI here: the library stays MPI-free and the round trip is tested without mpirun.
#ifndef DCTCAL_CALIBRATE_TASK_WIRE_H
#define DCTCAL_CALIBRATE_TASK_WIRE_H

#include <stddef.h>

#include "dctcal/calibrate.h"

/// Longest store label on the wire, terminator included ("<key>@fast#recheck" fits).
#define DCT_WIRE_LABEL_MAX (DCT_CALIB_KEY_MAX + 32)

/// A growing byte buffer (owned data, free with dct_wire_buffer_free).
typedef struct dct_wire_buffer {
    unsigned char *data;
    size_t size, capacity;
    bool nomem; ///< an append failed: the buffer is incomplete
} dct_wire_buffer;

void dct_wire_buffer_free(dct_wire_buffer *b);

/// Appends task t's result: status, message, search (trials included), full, have_full.
/// DCT_ERR_NOMEM.
dct_status dct_wire_pack_result(dct_wire_buffer *b, const dct_calib_task *t);

/// Reads a result written by dct_wire_pack_result into t (t->search is cleared first and
/// then owns new trials; the point, model, method, same_as and warm_from stay). *used
/// receives the bytes read. DCT_ERR_VALUE for a truncated or foreign buffer (t->search then
/// empty), DCT_ERR_NOMEM.
dct_status dct_wire_unpack_result(const unsigned char *data, size_t size, dct_calib_task *t, size_t *used);

/// Appends one evaluation record with its store label ("<key>@fast", ...). DCT_ERR_NOMEM.
dct_status dct_wire_pack_eval(dct_wire_buffer *b, const char *label, const dct_eval *e);

/// Reads a record written by dct_wire_pack_eval: the label into label[label_size]. *used
/// receives the bytes read. DCT_ERR_VALUE for a truncated or foreign buffer.
dct_status dct_wire_unpack_eval(const unsigned char *data, size_t size, char *label, size_t label_size, dct_eval *e,
                                size_t *used);

/// Appends a size_t as 8 bytes / reads it back (the MPI messages' task indices).
dct_status dct_wire_pack_u64(dct_wire_buffer *b, unsigned long long v);
dct_status dct_wire_unpack_u64(const unsigned char *data, size_t size, unsigned long long *v, size_t *used);

#endif
