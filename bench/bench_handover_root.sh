#!/bin/sh
# SPDX-License-Identifier: MIT
# Would a handover decision that is continuous in the parameters make the fast cost smooth, and
# at what price (issue 15 item 2; results/bench_calibrate.md, "A smooth handover root")?
# Builds a copy of HEAD whose handover root crosses the on-coming clutch's torque estimate with
# the input-torque estimate from the car's filtered acceleration (the one the on-coming law
# uses) instead of the off-going hub's, which carries the shuffle; then runs
# bench_cost_roughness.sh's 21 x 11 window sweep with both binaries.
# usage: bench/bench_handover_root.sh [BUILD [OUT]]   (defaults: build /tmp/bench_handover_root)
set -eu
BUILD=${1:-build}
OUT=${2:-/tmp/bench_handover_root}
rm -rf "$OUT"
mkdir -p "$OUT/src"
git archive HEAD | tar -x -C "$OUT/src"
root='g\[DCT_CONTROL_ROOT_HANDOVER\] = est->input_torque_nm\[DCT_CONTROL_OFF\]'
grep -q "$root" "$OUT/src/src/control/coordinated.c" ||
    { echo "src/control/coordinated.c: the handover root is not the expected line" >&2; exit 2; }
sed -i "s/$root/g[DCT_CONTROL_ROOT_HANDOVER] = est->input_torque_nm[DCT_CONTROL_ON]/" "$OUT/src/src/control/coordinated.c"
cmake -S "$OUT/src" -B "$OUT/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$OUT/build" -j2 --target dctcal >/dev/null
echo "dctcal $(git describe --always --dirty 2>/dev/null || echo unknown): the shipped root, then the car-acceleration root"
echo "## shipped root (off-going hub's acceleration)"
sh bench/bench_cost_roughness.sh "$BUILD" "$OUT/shipped"
echo "## car-acceleration root"
sh bench/bench_cost_roughness.sh "$OUT/build" "$OUT/smooth"
