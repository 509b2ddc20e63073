#!/bin/sh
# SPDX-License-Identifier: MIT
# How far each full-fidelity solver setting lands from a tight BDF run on the default problem:
# the paper's 3 x 3 levels at each stage (27 shifts) simulated with the shipped setting (ARKODE
# ERK, full_tolerance_factor 20), ERK at factors 10 and 5, CVODE Adams (factor 1, the setting
# before ERK) and BDF at rtol 1e-7 (every absolute tolerance x 1e-2), the reference. Per setting:
# the median and largest |difference| of shift time, hub speed std and cost against the
# reference, and how many of the 27 shift times differ by more than 1 ms.
# usage: bench/bench_integrator_agreement.sh [BUILD [OUT]]   Results: results/bench_simulate.md.
set -eu
BUILD=${1:-build}
OUT=${2:-/tmp/bench_integrator_agreement}
PROBLEM=problems/sedan_dct6.yaml
mkdir -p "$OUT"
: >"$OUT/wall.txt"

. bench/solver_variant.sh
solver_variant "$OUT" bdf_1e-7 bdf 1 1.0e-7 1.0e-10 1.0e-8 1.0e-12
solver_variant "$OUT" erk_20 erk 20 1.0e-5 1.0e-8 1.0e-6 1.0e-10
solver_variant "$OUT" erk_10 erk 10 1.0e-5 1.0e-8 1.0e-6 1.0e-10
solver_variant "$OUT" erk_5 erk 5 1.0e-5 1.0e-8 1.0e-6 1.0e-10
solver_variant "$OUT" adams adams 1 1.0e-5 1.0e-8 1.0e-6 1.0e-10

for setting in bdf_1e-7 erk_20 erk_10 erk_5 adams; do
    for stage in early metaphase final; do
        t0=$(date +%s.%N)
        "$BUILD/dctcal" optimize "$OUT/$setting.yaml" --stage "$stage" --method grid:levels --fidelity full --no-verify \
            --quiet --out "$OUT/${setting}_$stage"
        echo "$setting $stage $(echo "$(date +%s.%N) - $t0" | bc)" >>"$OUT/wall.txt"
    done
done

python3 - "$OUT" <<'PY'
import csv, statistics, sys
out = sys.argv[1]
def load(setting):
    rows = {}
    for stage in ("early", "metaphase", "final"):
        for r in csv.DictReader(open(f"{out}/{setting}_{stage}/evaluations.csv")):
            rows[(stage, r["rise_rate_bar_per_s"], r["max_pressure_bar"])] = r
    return rows
wall = {}
for line in open(f"{out}/wall.txt"):
    name, _, seconds = line.split()
    wall[name] = wall.get(name, 0.0) + float(seconds)
ref = load("bdf_1e-7")
print("| setting | wall, 27 shifts (s) | shift time: median / largest abs diff (ms) | shifts > 1 ms off | hub std: median / largest (rpm) | cost: median / largest (relative) |")
print("|---|---|---|---|---|---|")
names = {"bdf_1e-7": "BDF rtol 1e-7 (reference)", "erk_20": "ERK factor 20 (shipped)", "erk_10": "ERK factor 10",
         "erk_5": "ERK factor 5", "adams": "Adams factor 1 (before ERK)"}
for setting in ("erk_20", "erk_10", "erk_5", "adams", "bdf_1e-7"):
    run = load(setting)
    dt = [abs(float(run[k]["shift_time_s"]) - float(ref[k]["shift_time_s"])) * 1e3 for k in ref]
    ds = [abs(float(run[k]["hub_speed_std_rpm"]) - float(ref[k]["hub_speed_std_rpm"])) for k in ref]
    dc = [abs(float(run[k]["cost"]) - float(ref[k]["cost"])) / float(ref[k]["cost"]) for k in ref]
    print(f"| {names[setting]} | {wall[setting]:.1f} | {statistics.median(dt):.2f} / {max(dt):.2f} | "
          f"{sum(d > 1.0 for d in dt)} of {len(dt)} | {statistics.median(ds):.2f} / {max(ds):.2f} | "
          f"{statistics.median(dc):.1e} / {max(dc):.1e} |")
PY
