#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The paper's own situation (its section 2.9): the test car's shift time differs from the
# simulation, blamed on the idealised actuator. Three "measured" shifts are synthesised from
# the full-fidelity plant with a hydraulic lag the nominal model lacks (30 ms lag, 12 ms dead
# time), a ±5 % perturbed plant and 2 rpm sensor noise; then diagnosed without the truth.
# usage: bench/diagnose_paper_lag.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
build=${1:-build}
out=${2:-results/diagnose_paper_lag}
data=$(mktemp -d)
trap 'rm -rf "$data"' EXIT
i=0
for rise in 12 22 32; do
  i=$((i + 1))
  "$build/dctcal" synth problems/sedan_dct6.yaml --effect hydraulic_lag:tau_s=0.03,dead_time_s=0.012 \
    --rise-rate "$rise" --max-pressure 5.5 --perturb 0.05 --noise-rpm 2 --seed "$i" --out "$data/shift$i" --quiet
done
"$build/dctcal" diagnose problems/sedan_dct6.yaml "$data/shift1.csv" "$data/shift2.csv" "$data/shift3.csv" --out "$out"
