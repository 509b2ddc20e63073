#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Batch speed-up of `dctcal calibrate` on this machine: the whole default calibration
# (3 stages + 7 life points) with 1 and with 2 threads, twice each, alternating, and
# whether the tables are byte-identical. Writes a markdown table to stdout.
# usage: bench/bench_batch.sh [BUILD_DIR] [PROBLEM]
set -euo pipefail
build=${1:-build}
problem=${2:-problems/sedan_dct6.yaml}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
declare -A best
for round in 1 2; do
  for t in 1 2; do
    start=$(date +%s.%N)
    "$build/dctcal" calibrate "$problem" --out "$tmp/t$t" --threads "$t" --quiet
    end=$(date +%s.%N)
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.3f", b - a }')
    echo "round $round, $t thread(s): $wall s" >&2
    if [ -z "${best[$t]:-}" ] || awk -v w="$wall" -v b="${best[$t]}" 'BEGIN { exit !(w < b) }'; then best[$t]=$wall; fi
  done
done
same=no
cmp -s "$tmp/t1/calibration.csv" "$tmp/t2/calibration.csv" && cmp -s "$tmp/t1/calibration.dcm" "$tmp/t2/calibration.dcm" \
  && cmp -s "$tmp/t1/calibration.cdfx" "$tmp/t2/calibration.cdfx" && cmp -s "$tmp/t1/calibration.json" "$tmp/t2/calibration.json" && same=yes
printf '| threads | best wall time of 2 runs (s) |\n|---|---|\n| 1 | %.2f |\n| 2 | %.2f |\n\n' "${best[1]}" "${best[2]}"
printf 'Speed-up on %s cores: %.2fx. Tables byte-identical between 1 and 2 threads: %s.\n' "$(nproc)" \
  "$(awk -v a="${best[1]}" -v b="${best[2]}" 'BEGIN { print a / b }')" "$same"
