// SPDX-License-Identifier: MIT
/// Private: whether an MPI launcher (mpirun, mpiexec, srun) started this process, from the
/// variables Open MPI, PMI and PMIx set for every rank. A plain `dctcal` never starts MPI.
#ifndef DCTCAL_BASE_MPI_LAUNCH_H
#define DCTCAL_BASE_MPI_LAUNCH_H

#include <stdbool.h>
#include <stdlib.h>

static inline bool dct_launched_by_mpi(void)
{
    return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMI_SIZE") || getenv("PMIX_RANK");
}

#endif
