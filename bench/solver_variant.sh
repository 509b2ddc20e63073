# SPDX-License-Identifier: MIT
# Sourced by the benches that compare solver settings (bench_cost_resolution.sh, bench_speed_vs_c3180af.sh,
# bench_integrator_agreement.sh): solver_variant DIR NAME INTEGRATOR FACTOR RTOL ANGLE SPEED
# DISPLACEMENT writes DIR/NAME.yaml, a copy of $PROBLEM with the full-fidelity integrator, the
# full-fidelity factor, rtol and the three absolute tolerances replaced, the label map made
# absolute; it exits 2 when a line it must replace is not there.
solver_variant() {
    sed -e "s/^  integrator_full: .*/  integrator_full: $3/" \
        -e "s/^  full_tolerance_factor: .*/  full_tolerance_factor: $4/" \
        -e "s/^  rtol: 1.0e-5/  rtol: $5/" \
        -e "s/^  atol_angle_rad: 1.0e-8/  atol_angle_rad: $6/" \
        -e "s/^  atol_speed_radps: 1.0e-6/  atol_speed_radps: $7/" \
        -e "s/^  atol_displacement_m: 1.0e-10/  atol_displacement_m: $8/" \
        -e "s#^  label_map: \([^ ]*\)#  label_map: $(pwd)/problems/\1#" "$PROBLEM" >"$1/$2.yaml"
    for key in "integrator_full: $3" "full_tolerance_factor: $4" "rtol: $5" "atol_angle_rad: $6" "atol_speed_radps: $7" \
        "atol_displacement_m: $8"; do
        grep -q "^  $key" "$1/$2.yaml" || { echo "$PROBLEM: no solver line for $key" >&2; exit 2; }
    done
}
