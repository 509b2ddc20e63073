#!/bin/bash
# SPDX-License-Identifier: MIT
# dctcal calibrate over MPI ranks on a Slurm cluster (docs/mpi.md). One rank per core: rank 0
# dispatches and searches too, ranks 1..N-1 search. Submit: sbatch docs/slurm/dctcal_calibrate.sbatch
# Resubmit the same script after a time-out or a node failure: --resume (below, on by RESUME=1)
# recomputes nothing the store already holds.
#SBATCH --job-name=dctcal-calibrate
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=08:00:00
#SBATCH --output=dctcal-calibrate-%j.log
set -euo pipefail
PROBLEM=${PROBLEM:-problems/sedan_dct6.yaml}
OUT=${OUT:-calibration}            # on a shared file system: rank 0 writes the tables and the store here
RESUME=${RESUME:-0}
# Each worker keeps a scratch store in TMPDIR: node-local disk, not the shared file system.
export TMPDIR=${SLURM_TMPDIR:-${TMPDIR:-/tmp}}
args=(calibrate "$PROBLEM" --out "$OUT")
[ "$RESUME" = 1 ] && args+=(--resume)
# srun starts the ranks through PMIx; "mpirun -np $SLURM_NTASKS build/dctcal ..." works as well.
srun --mpi=pmix build/dctcal "${args[@]}"
