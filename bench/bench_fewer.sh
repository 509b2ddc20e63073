#!/bin/sh
# SPDX-License-Identifier: MIT
# Fewer simulations per table entry (issue 15 item 2): `dctcal calibrate` of the default
# problem with the strategies on (--set warm_start=true --set noise_stop=true) and off
# (--set warm_start=false --set noise_stop=false: the defaults), same binary, same
# physics; then simulations per search, re-checks, totals and every table row's cost
# (bench/count_fewer.py). Results: results/bench_calibrate.md, "Fewer simulations".
#
# usage: bench/bench_fewer.sh [BUILD [FIDELITY [OUT]]]   (defaults: build fast /tmp/bench_fewer)
set -eu
BUILD=${1:-build}
FIDELITY=${2:-fast}
OUT=${3:-/tmp/bench_fewer}
BIN="$BUILD/dctcal"
PROBLEM=problems/sedan_dct6.yaml
export SOURCE_DATE_EPOCH=1797500000
rm -rf "$OUT/on" "$OUT/off"
mkdir -p "$OUT"
now() { date +%s.%N; }
run() { # name, extra arguments
    name=$1
    shift
    t0=$(now)
    "$BIN" calibrate "$PROBLEM" --fidelity "$FIDELITY" --no-verify --threads 2 --quiet --out "$OUT/$name" "$@" \
        >"$OUT/$name.log" 2>&1
    t1=$(now)
    echo "$name: $(echo "$t1 - $t0" | bc) s wall" | tee -a "$OUT/times.txt"
}
: >"$OUT/times.txt"
echo "dctcal $(git describe --always --dirty 2>/dev/null || echo unknown), fidelity $FIDELITY, 2 threads"
run on --set warm_start=true --set noise_stop=true
run off --set warm_start=false --set noise_stop=false
python3 bench/count_fewer.py "$OUT/on" "$OUT/off" "$FIDELITY"
