#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# How much one full-fidelity shift slows down when the other core runs one too (shared
# caches, memory, clock): the per-shift wall time alone and in pairs, N times each,
# alternating. Writes a markdown line to stdout.
# usage: bench/bench_contention.sh [BUILD_DIR] [PROBLEM] [N]
set -euo pipefail
build=${1:-build}
problem=${2:-problems/sedan_dct6.yaml}
n=${3:-8}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
one() { # prints the wall time of one simulate run
  local s e
  s=$(date +%s.%N)
  "$build/dctcal" simulate "$problem" --stage final --fidelity full --no-plot --quiet --out "$tmp/$1"
  e=$(date +%s.%N)
  awk -v a="$s" -v b="$e" 'BEGIN { printf "%.4f\n", b - a }'
}
alone=0; paired=0
for i in $(seq 1 "$n"); do
  a=$(one a)
  one p1 > "$tmp/t1" & one p2 > "$tmp/t2"; wait
  alone=$(awk -v s="$alone" -v x="$a" 'BEGIN { print s + x }')
  paired=$(awk -v s="$paired" -v x="$(cat "$tmp/t1")" -v y="$(cat "$tmp/t2")" 'BEGIN { print s + (x + y) / 2 }')
done
awk -v a="$alone" -v p="$paired" -v n="$n" 'BEGIN { printf "one shift alone %.3f s, with the other core busy %.3f s: x%.3f (mean of %d)\n", a / n, p / n, p / a, n }'
