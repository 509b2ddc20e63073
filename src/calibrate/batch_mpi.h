// SPDX-License-Identifier: MIT
/// The calibration batch over MPI ranks (docs/mpi.md). Built into the dctcal executable only
/// when CMake finds MPI (DCTCAL_HAVE_MPI); the library stays MPI-free.
///
/// Rank 0 is the master: it plans the batch (dct_calib_plan, the same on every rank),
/// dispatches ready tasks longest-first to idle ranks (a task is ready when its warm_from
/// tasks are done; their results travel with it), runs one task at a time itself on a
/// thread of its own, receives every evaluation as it completes and writes it to the one
/// evaluation store (the single writer), then receives each task's result. Ranks 1..N-1 are
/// workers: one task at a time, evaluations into a scratch store whose put hook forwards each
/// record to the master. Results travel as bits (task_wire.h): the tables are the same as
/// one process's.
#ifndef DCTCAL_CALIBRATE_BATCH_MPI_H
#define DCTCAL_CALIBRATE_BATCH_MPI_H

#include <stdio.h>

#include "dctcal/calibrate.h"

/// Starts MPI when a launcher started this process (OMPI_COMM_WORLD_SIZE, PMI_SIZE or
/// PMIX_RANK in the environment; a plain `dctcal` never initialises MPI). *rank and *size
/// receive the process's place (0 and 1 without a launcher). Returns true when there is more
/// than one rank (the batch then runs over MPI). DCT_ERR_* is not needed: MPI aborts on error.
bool dct_mpi_begin(int *rank, int *size);

/// Every rank's exit code of the set-up, agreed: the largest. Call on every rank, or none.
int dct_mpi_agree(int rc);

/// MPI_Finalize, when dct_mpi_begin initialised MPI.
void dct_mpi_end(void);

/// Rank 0's batch: same contract as dct_calib_run_batch (statuses and messages), with the
/// searches spread over the ranks. Writes one line per rank to log (may be NULL): searches,
/// real evaluations and busy seconds (docs/mpi.md, results/scaling.md).
dct_status dct_calib_run_batch_mpi(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, FILE *log,
                                   char *msg, size_t msg_size);

/// A worker rank's part: runs the tasks rank 0 sends until it says stop. b is the batch as
/// planned on this rank (its store is ignored: the records go to rank 0). Returns DCT_OK, or
/// DCT_ERR_IO when the scratch store cannot be made (message in msg; the job then stops).
dct_status dct_calib_mpi_worker(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, char *msg,
                                size_t msg_size);

#endif
