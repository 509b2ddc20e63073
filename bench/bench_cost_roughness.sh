#!/bin/sh
# SPDX-License-Identifier: MIT
# How rough the fast-fidelity cost is where the searches end (results/bench_calibrate.md, "The
# fast table with the fast fidelity's own noise"):
#  1. a 21 x 11 sweep of 36-40 bar/s x 3.0-3.5 bar at the metaphase (130 N m: the problem's own
#     throttle), on a copy of the default problem with the box narrowed to that window;
#  2. given two bench_fewer.sh runs (ON and OFF folders), the 130 N m rows' optima at 75 000 and
#     125 000 km simulated at the level's throttle at rtol 1e-5 (the default, which must give
#     the row's cost), 1e-7 and 1e-9 (every absolute tolerance x 1e-2 / 1e-4): whether the rows
#     differ in the model or in the integration.
# usage: bench/bench_cost_roughness.sh [BUILD [OUT [ON_DIR OFF_DIR]]]
set -eu
BUILD=${1:-build}
OUT=${2:-/tmp/bench_cost_roughness}
ON=${3:-}
OFF=${4:-}
PROBLEM=problems/sedan_dct6.yaml
mkdir -p "$OUT"
here=$(pwd)
absolute_labels() { sed -e "s#^  label_map: \([^ ]*\)#  label_map: $here/problems/\1#"; }

sed -e 's/^  rise_rate_bar_per_s: {min: 5,   max: 40,  nominal: 20,  levels: \[10, 20, 35\]}/  rise_rate_bar_per_s: {min: 36, max: 40, nominal: 38, levels: [37, 38, 39]}/' \
    -e 's/^  max_pressure_bar:    {min: 3.0, max: 8.0, nominal: 5.5, levels: \[4.0, 5.5, 7.0\]}/  max_pressure_bar: {min: 3.0, max: 3.5, nominal: 3.2, levels: [3.1, 3.2, 3.3]}/' \
    "$PROBLEM" | absolute_labels >"$OUT/window.yaml"
grep -q 'min: 36, max: 40' "$OUT/window.yaml" && grep -q 'min: 3.0, max: 3.5' "$OUT/window.yaml" ||
    { echo "$PROBLEM: the shift's ranges are not the expected ones" >&2; exit 2; }
"$BUILD/dctcal" sweep "$OUT/window.yaml" --stage metaphase --grid 21x11 --fidelity fast --quiet --out "$OUT/sweep"
python3 - "$OUT/sweep/sweep.csv" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["feasible"] == "1"]
best = min(rows, key=lambda r: float(r["cost"]))
print(f"window best: {float(best['cost']):.6f} at ({float(best['rise_rate_bar_per_s']):.1f} bar/s, {float(best['max_pressure_bar']):.2f} bar)")
print("| rise rate (bar/s) at 3.25 bar | cost | hub speed std (rpm) | friction loss (J) | shift time (ms) |")
print("|---|---|---|---|---|")
for r in sorted(rows, key=lambda r: float(r["rise_rate_bar_per_s"])):
    if abs(float(r["max_pressure_bar"]) - 3.25) < 1e-9:
        print(f"| {float(r['rise_rate_bar_per_s']):.1f} | {float(r['cost']):.6f} | {float(r['hub_speed_std_rpm']):.4f} | "
              f"{float(r['friction_loss_J']):.2f} | {1e3 * float(r['shift_time_s']):.2f} |")
PY

[ -n "$ON" ] && [ -n "$OFF" ] || exit 0
for t in 5 7 9; do
    case $t in
    5) a=1.0e-8 s=1.0e-6 d=1.0e-10 ;;
    7) a=1.0e-10 s=1.0e-8 d=1.0e-12 ;;
    9) a=1.0e-12 s=1.0e-10 d=1.0e-14 ;;
    esac
    sed -e "s/^  rtol: 1.0e-5/  rtol: 1.0e-$t/" -e "s/^  atol_angle_rad: 1.0e-8/  atol_angle_rad: $a/" \
        -e "s/^  atol_speed_radps: 1.0e-6/  atol_speed_radps: $s/" -e "s/^  atol_displacement_m: 1.0e-10/  atol_displacement_m: $d/" \
        "$PROBLEM" | absolute_labels >"$OUT/rtol_1e-$t.yaml"
    grep -q "^  rtol: 1.0e-$t" "$OUT/rtol_1e-$t.yaml" || { echo "$PROBLEM: no rtol line" >&2; exit 2; }
done
echo
echo "| run | life (km) | rise rate | max pressure | the row's cost | cost at rtol 1e-5 | 1e-7 | 1e-9 |"
echo "|---|---|---|---|---|---|---|---|"
for run in "$ON" "$OFF"; do
    for life in 75000 125000; do
        point=$(grep -v '^#' "$run/calibration.csv" |
            awk -F, -v life="$life" '$1 == "life" && $3 == 130 && $6 == life { print $7, $8, $4, $9 }')
        [ -n "$point" ] || { echo "$run/calibration.csv: no 130 N m row at $life km" >&2; exit 2; }
        set -- $point
        costs=""
        for t in 5 7 9; do
            # the level's throttle (its engine torque is 130 N m), not the shift's own 0.4
            sed "s/^  throttle: 0.4$/  throttle: $3/" "$OUT/rtol_1e-$t.yaml" >"$OUT/point.yaml"
            grep -q "^  throttle: $3$" "$OUT/point.yaml" || { echo "$PROBLEM: no shift throttle line" >&2; exit 2; }
            "$BUILD/dctcal" optimize "$OUT/point.yaml" --life-km "$life" --method grid:levels --set "levels_x0=$1" \
                --set "levels_x1=$2" --fidelity fast --no-verify --quiet --out "$OUT/point_$t"
            costs="$costs | $(python3 -c 'import csv, sys; print(next(csv.DictReader(open(sys.argv[1])))["cost"])' "$OUT/point_$t/evaluations.csv")"
        done
        echo "| $run | $life | $1 | $2 | $4$costs |"
    done
done
