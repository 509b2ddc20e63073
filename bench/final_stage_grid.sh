#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Final-stage metrics at the paper's 3x3 levels (rise rate 10/20/35 bar/s x max pressure
# 4/5.5/7 bar), full fidelity, one `dctcal simulate` per point, read from metrics.json.
# Prints one markdown table to stdout. Extra arguments go to every simulate call, e.g.
#   bench/final_stage_grid.sh build problems/sedan_dct6.yaml --damping-scale 0.5
#   bench/final_stage_grid.sh build problems/sedan_dct6.yaml --friction-law linear
# usage: bench/final_stage_grid.sh [BUILD_DIR] [PROBLEM] [simulate options...]
set -euo pipefail
build=${1:-build}
problem=${2:-problems/sedan_dct6.yaml}
shift $(( $# >= 2 ? 2 : $# ))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "Final stage, full fidelity: \`dctcal simulate $problem --stage final $*\`"
echo
echo "| rise bar/s | p_max bar | sync | shift time s | std rpm | stick-slip | friction loss J | end slip rpm | mu floor s | wall s |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for r in 10 20 35; do
  for p in 4 5.5 7; do
    start=$(date +%s.%N)
    if ! "$build/dctcal" simulate "$problem" --stage final --rise-rate "$r" --max-pressure "$p" \
         --out "$tmp/x" --no-plot --quiet "$@" 2> "$tmp/err"; then
      echo "| $r | $p | run failed: $(head -c 120 "$tmp/err" | tr '\n|' '  ') | | | | | | | |"
      continue
    fi
    end=$(date +%s.%N)
    python3 - "$tmp/x/metrics.json" "$r" "$p" "$start" "$end" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
def f(key, fmt):
    v = m.get(key)
    return "n/a" if v is None else format(v, fmt)
wall = float(sys.argv[5]) - float(sys.argv[4])
print(f"| {sys.argv[2]} | {sys.argv[3]} | {m.get('synchronised')} | {f('shift_time_s', '.4f')} | "
      f"{f('hub_speed_std_rpm', '.1f')} | {f('stick_slip_count', 'd')} | {f('friction_loss_J', '.0f')} | "
      f"{f('end_slip_rpm', '.1f')} | {f('mu_floor_time_s', '.4f')} | {wall:.2f} |")
PY
  done
done
