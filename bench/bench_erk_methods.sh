#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every explicit Runge-Kutta pair `solver.erk_method` offers, at full fidelity on one file
# (default bench/c3180af_physics.yaml: c3180af's physics, which converge; results/bench_simulate.md)
# with its own solver section otherwise (integrator erk, full_tolerance_factor as written):
# steps, RHS evaluations, wall time of the run (metrics.json's solver block, one run each) and
# the metrics against a BDF run at rtol 1e-9 (atols x 1e-4, no full-fidelity factor).
# usage: bench/bench_erk_methods.sh [BUILD_DIR (default build)] [PROBLEM]
set -euo pipefail
build=${1:-build}
problem=${2:-bench/c3180af_physics.yaml}
cd "$(git rev-parse --show-toplevel)"
bin=$build/dctcal
[ -x "$bin" ] || { echo "no $bin: build this checkout first" >&2; exit 2; }
grep -q '^  integrator_full: erk' "$problem" || { echo "$problem: integrator_full is not erk" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -e 's/^  integrator_full: .*/  integrator_full: bdf/' \
    -e 's/^  full_tolerance_factor: .*/  full_tolerance_factor: 1/' \
    -e 's/^  rtol: 1.0e-5/  rtol: 1.0e-9/' \
    -e 's/^  atol_angle_rad: 1.0e-8/  atol_angle_rad: 1.0e-12/' \
    -e 's/^  atol_speed_radps: 1.0e-6/  atol_speed_radps: 1.0e-10/' \
    -e 's/^  atol_displacement_m: 1.0e-10/  atol_displacement_m: 1.0e-14/' "$problem" > "$tmp/reference.yaml"
grep -q '^  rtol: 1.0e-9' "$tmp/reference.yaml" || { echo "$problem: no 'rtol: 1.0e-5' line" >&2; exit 2; }
"$bin" simulate "$tmp/reference.yaml" --out "$tmp/reference" --quiet --no-plot
methods="cash_karp_6_4_5 dormand_prince_7_4_5 fehlberg_6_4_5 bogacki_shampine_4_2_3 zonneveld_5_3_4 ark436l2sa_6_3_4 verner_8_5_6 fehlberg_13_7_8"
for m in $methods; do
  sed "s/^  integrator_full: erk.*/  integrator_full: erk\n  erk_method: $m/" "$problem" > "$tmp/$m.yaml"
  "$bin" simulate "$tmp/$m.yaml" --out "$tmp/$m" --quiet --no-plot
  echo "method $m done" >&2
done
labels=()
runs=()
for m in $methods; do labels+=(--label "$m"); runs+=("$tmp/$m"); done
tools/compare_runs.py "$tmp/reference" "${runs[@]}" "${labels[@]}"
