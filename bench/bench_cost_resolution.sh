#!/bin/sh
# SPDX-License-Identifier: MIT
# How well the full-fidelity cost is resolved by the integrator: the cluster of
# bench/bench_cost_noise.sh (12 shifts 1e-5 bar/s and 1e-5 bar apart around 38 bar/s,
# 3.4 bar) under the shipped solver settings (ARKODE ERK, full_tolerance_factor 20) and the
# pre-ERK ones (CVODE Adams, factor 1), and its first point under BDF at rtol 1e-7, 1e-9 and
# 1e-10 (every absolute tolerance x 1e-2 / 1e-4 / 1e-5), per stage. The spread of the means is
# what the solver settings alone move the cost; the cluster's spread is the local noise. Then,
# for each BDF setting, the final stage's first point simulated: the off-going clutch's mode
# changes before the inertia phase and the inertia phase's start (events.csv).
# usage: bench/bench_cost_resolution.sh [BUILD [OUT]]
# Results: results/bench_calibrate.md, "Cost noise".
set -eu
BUILD=${1:-build}
OUT=${2:-/tmp/bench_cost_resolution}
PROBLEM=problems/sedan_dct6.yaml
mkdir -p "$OUT"

. bench/solver_variant.sh
solver_variant "$OUT" shipped erk 20 1.0e-5 1.0e-8 1.0e-6 1.0e-10
solver_variant "$OUT" adams adams 1 1.0e-5 1.0e-8 1.0e-6 1.0e-10
solver_variant "$OUT" bdf_1e-7 bdf 1 1.0e-7 1.0e-10 1.0e-8 1.0e-12
solver_variant "$OUT" bdf_1e-9 bdf 1 1.0e-9 1.0e-12 1.0e-10 1.0e-14
solver_variant "$OUT" bdf_1e-10 bdf 1 1.0e-10 1.0e-13 1.0e-11 1.0e-15

echo "| stage | solver | shifts | mean cost | relative std | mean shift time (ms) | cost - BDF 1e-9 (relative) |"
echo "|---|---|---|---|---|---|---|"
for stage in early final; do
    for setting in bdf_1e-10 bdf_1e-9 bdf_1e-7 adams shipped; do
        case $setting in
        bdf_*) x0=38 x1=3.4 ;;
        *) x0=38,38.00001,38.00002,38.00003 x1=3.4,3.40001,3.40002 ;;
        esac
        "$BUILD/dctcal" optimize "$OUT/$setting.yaml" --stage "$stage" --method grid:levels \
            --set levels_x0=$x0 --set levels_x1=$x1 --fidelity full --no-verify --quiet --out "$OUT/${stage}_$setting"
    done
    python3 - "$OUT" "$stage" <<'PY'
import csv, statistics, sys
out, stage = sys.argv[1], sys.argv[2]
def load(setting):
    rows = list(csv.DictReader(open(f"{out}/{stage}_{setting}/evaluations.csv")))
    return [float(r["cost"]) for r in rows], [float(r["shift_time_s"]) for r in rows]
ref = load("bdf_1e-9")[0][0]
names = {"bdf_1e-10": "BDF rtol 1e-10", "bdf_1e-9": "BDF rtol 1e-9", "bdf_1e-7": "BDF rtol 1e-7", "adams": "Adams rtol 1e-5 (before ERK)",
         "shipped": "ERK, factor 20 (shipped)"}
for setting in ("bdf_1e-10", "bdf_1e-9", "bdf_1e-7", "adams", "shipped"):
    c, t = load(setting)
    m = statistics.mean(c)
    std = f"{statistics.pstdev(c) / m:.2e}" if len(c) > 1 else "-"
    print(f"| {stage} | {names[setting]} | {len(c)} | {m:.6f} | {std} | {1e3 * statistics.mean(t):.2f} | {(m - ref) / ref:+.2e} |")
PY
done

echo
echo "| solver (final stage, 38 bar/s, 3.4 bar) | off-going mode changes before the inertia phase | inertia phase from (s) |"
echo "|---|---|---|"
for setting in bdf_1e-10 bdf_1e-9 bdf_1e-7; do
    "$BUILD/dctcal" simulate "$OUT/$setting.yaml" --stage final --rise-rate 38 --max-pressure 3.4 --no-plot --quiet \
        --out "$OUT/events_$setting"
    python3 - "$OUT/events_$setting/events.csv" "$setting" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t_inertia = next(float(r["time_s"]) for r in rows if r["element"] == "shift" and r["to"] == "inertia")
changes = sum(1 for r in rows if r["element"] == "odd" and float(r["time_s"]) < t_inertia)
print(f"| {sys.argv[2].replace('_', ' rtol ')} | {changes} | {t_inertia:.6f} |")
PY
done
