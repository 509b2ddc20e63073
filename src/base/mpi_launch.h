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

/// This process's rank as the launcher set it (0 without one): before MPI starts, only rank 0
/// speaks, so a usage error is said once, not once per rank.
static inline long dct_launched_rank(void)
{
    const char *names[] = {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        const char *v = getenv(names[i]);
        if (v && *v) return strtol(v, NULL, 10);
    }
    return 0;
}

#endif
