#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Which of Ipopt's defaults matter on the default problem: `dctcal optimize --method ipopt`
# at every stage (fast fidelity, the problem's budget) with the defaults, then with one
# setting changed at a time. Reports the best cost's gap to the dense-grid optimum of
# results/compare/compare.csv and the simulations until within 1 % of it.
# usage: bench/bench_ipopt.sh [BUILD_DIR] [PROBLEM]
set -euo pipefail
build=${1:-build}
problem=${2:-problems/sedan_dct6.yaml}
ref_csv=results/compare/compare.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
configs=("defaults" "fd_step=0.001" "ipopt_start_margin=0.1667" "ipopt_starts=1" "ipopt_first_step=1"
         "ipopt_mu_init=0.1" "fd_step=0.001 ipopt_start_margin=0.1667")
printf '| setting changed | early | metaphase | final |\n|---|---|---|---|\n'
for cfg in "${configs[@]}"; do
  row="| ${cfg} |"
  for stage in early metaphase final; do
    sets=()
    if [ "$cfg" != "defaults" ]; then for kv in $cfg; do sets+=(--set "$kv"); done; fi
    "$build/dctcal" optimize "$problem" --stage "$stage" --method ipopt --fidelity fast --no-verify --quiet \
      "${sets[@]}" --out "$tmp/o"
    ref=$(awk -F, -v s="$stage" '$1 == s && $2 == "grid" { print $5 }' "$ref_csv")
    # evaluations.csv columns: index,phase,cache_hit,x0,x1,cost,smooth_cost,g0,g1,feasible,...
    cell=$(awk -F, -v ref="$ref" 'NR > 1 {
        if ($3 == 0) n++
        if ($10 == 1 && (best == "" || $6 < best)) best = $6
        if (to == "" && best != "" && best <= 1.01 * ref) to = n
      } END { printf "%+.2f %%, %s", 100 * (best / ref - 1), (to == "" ? "not within " n : to " sims") }' "$tmp/o/evaluations.csv")
    row="$row $cell |"
  done
  echo "$row"
done
