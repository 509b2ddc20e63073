#!/bin/sh
# SPDX-License-Identifier: MIT
# Relative cost noise of the simulation (calibration.cost_noise_rel): 12 shifts 1e-5 bar/s and
# 1e-5 bar apart (a 4 x 3 grid:levels around 38 bar/s, 3.4 bar), per stage and fidelity; the
# cost's real slope over 3e-5 bar/s is negligible, so the spread is the simulation's noise.
# usage: bench/bench_cost_noise.sh [BUILD [OUT]]   Results: results/bench_calibrate.md, "Cost noise".
set -eu
BUILD=${1:-build}
OUT=${2:-/tmp/bench_cost_noise}
mkdir -p "$OUT"
for stage in early final; do
    for fidelity in fast full; do
        "$BUILD/dctcal" optimize problems/sedan_dct6.yaml --stage "$stage" --method grid:levels \
            --set levels_x0=38,38.00001,38.00002,38.00003 --set levels_x1=3.4,3.40001,3.40002 \
            --fidelity "$fidelity" --no-verify --quiet --out "$OUT/${stage}_$fidelity"
        python3 - "$OUT/${stage}_$fidelity/evaluations.csv" "$stage" "$fidelity" <<'PY'
import csv, statistics, sys
c = [float(r["cost"]) for r in csv.DictReader(open(sys.argv[1]))]
m = statistics.mean(c)
print(f"| {sys.argv[2]} | {sys.argv[3]} | {len(c)} | {m:.6f} | {statistics.pstdev(c) / m:.2e} | {(max(c) - min(c)) / m:.2e} |")
PY
    done
done
