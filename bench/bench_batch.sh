#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Batch speed-up of `dctcal calibrate` on this machine: the whole calibration of PROBLEM
# (default: the default problem, 3 stages + 13 life points, 9 distinct searches) with 1 and
# with 2 threads, twice each, alternating, and whether the tables are byte-identical.
# With --life7 the problem's life axis is replaced by the former 7 points (0, 50 000, ...,
# 300 000 km: 5 distinct searches) to show how the speed-up depends on the number of searches.
# Writes a markdown table to stdout, the individual runs (with the hypervisor's steal time)
# to stderr. ROUNDS=N in the environment sets the rounds (default 2).
# usage: bench/bench_batch.sh [BUILD_DIR] [PROBLEM] [--life7]
set -euo pipefail
build=${1:-build}
problem=${2:-problems/sedan_dct6.yaml}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ "${3:-}" = "--life7" ]; then
  sed 's/^  life_points_km: .*/  life_points_km: [0, 50000, 100000, 150000, 200000, 250000, 300000]/' "$problem" > "$tmp/life7.yaml"
  grep -q '^  life_points_km: \[0, 50000, 100000,' "$tmp/life7.yaml" || { echo "no life_points_km line in $problem" >&2; exit 2; }
  problem=$tmp/life7.yaml
fi
rounds=${ROUNDS:-2}
# CPU time the hypervisor gave to other guests (steal), in seconds, from /proc/stat.
hz=$(getconf CLK_TCK)
steal_s() { awk -v hz="$hz" '/^cpu / { print $9 / hz }' /proc/stat; }
declare -A best
for round in $(seq 1 "$rounds"); do
  for t in 1 2; do
    steal0=$(steal_s)
    start=$(date +%s.%N)
    "$build/dctcal" calibrate "$problem" --out "$tmp/t$t" --threads "$t" --quiet
    end=$(date +%s.%N)
    steal1=$(steal_s)
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.3f", b - a }')
    echo "round $round, $t thread(s): $wall s (steal $(awk -v a="$steal0" -v b="$steal1" 'BEGIN { printf "%.1f", b - a }') s)" >&2
    if [ -z "${best[$t]:-}" ] || awk -v w="$wall" -v b="${best[$t]}" 'BEGIN { exit !(w < b) }'; then best[$t]=$wall; fi
  done
done
same=no
cmp -s "$tmp/t1/calibration.csv" "$tmp/t2/calibration.csv" && cmp -s "$tmp/t1/calibration.dcm" "$tmp/t2/calibration.dcm" \
  && cmp -s "$tmp/t1/calibration.cdfx" "$tmp/t2/calibration.cdfx" && cmp -s "$tmp/t1/calibration.json" "$tmp/t2/calibration.json" && same=yes
printf '| threads | best wall time of %s runs (s) |\n|---|---|\n| 1 | %.2f |\n| 2 | %.2f |\n\n' "$rounds" "${best[1]}" "${best[2]}"
printf 'Speed-up on %s cores: %.2fx. Tables byte-identical between 1 and 2 threads: %s.\n' "$(nproc)" \
  "$(awk -v a="${best[1]}" -v b="${best[2]}" 'BEGIN { print a / b }')" "$same"
