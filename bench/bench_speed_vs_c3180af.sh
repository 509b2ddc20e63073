#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Whole-process wall time of `dctcal simulate` at full fidelity, this build against the build
# at commit c3180af, on the same physics (issue 15 item 1): c3180af runs its own default problem,
# this build runs bench/c3180af_physics.yaml (today's default problem with c3180af's paper
# release, no backlash, linear friction law with c3180af's gradients and c3180af's damping; the
# file says why each key). The two commands are otherwise the same, `simulate FILE --out DIR
# --quiet`, timed once with the plot (gnuplot writes shift.png inside the timed command) and once
# with --no-plot, alternating old/new in every round. Prints the median wall times and the
# ratios, then each build's metrics against a reference run of this build on the same file at
# rtol 1e-9 (BDF, absolute tolerances scaled by the same 1e-4, as bench/bench_simulate.c does).
#
# c3180af is cloned from this repository into $OLD_DIR (default /tmp/dctcal_c3180af) and built
# there (cmake Release, target dctcal) unless $OLD_DIR/build/dctcal exists already.
# SAME_SPAN=1 in the environment ends today's run where c3180af's ends (see below).
# usage: bench/bench_speed_vs_c3180af.sh [ROUNDS (default 5)] [BUILD_DIR (default build)] [PROBLEM]
set -euo pipefail
rounds=${1:-5}
build=${2:-build}
problem=${3:-bench/c3180af_physics.yaml}
root=$(git rev-parse --show-toplevel)
cd "$root"
old_dir=${OLD_DIR:-/tmp/dctcal_c3180af}
old_bin=$old_dir/build/dctcal
new_bin=$build/dctcal
[ -x "$new_bin" ] || { echo "no $new_bin: build this checkout first" >&2; exit 2; }
if [ ! -x "$old_bin" ]; then
  rm -rf "$old_dir"
  git clone --quiet --no-checkout "$root" "$old_dir"
  git -C "$old_dir" checkout --quiet c3180af
  cmake -S "$old_dir" -B "$old_dir/build" -DCMAKE_BUILD_TYPE=Release > "$old_dir/cmake.log"
  cmake --build "$old_dir/build" -j2 --target dctcal > "$old_dir/build.log"
fi
old_problem=$old_dir/problems/sedan_dct6.yaml
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# SAME_SPAN=1: also c3180af's simulated span. Today's run lasts max(post_shift_time_s 0.3,
# metrics.shuffle_window_s 0.5) after t_sync, c3180af's 0.3 s: a 0.3 s shuffle window ends both
# at t_sync + 0.3 (a metric window, not physics; the shuffle metric then covers 0.3 s).
if [ "${SAME_SPAN:-0}" = 1 ]; then
  sed 's/^metrics:$/metrics:\n  shuffle_window_s: 0.3/' "$problem" > "$tmp/same_span.yaml"
  grep -q '^  shuffle_window_s: 0.3' "$tmp/same_span.yaml" || { echo "$problem: no metrics: line" >&2; exit 2; }
  problem=$tmp/same_span.yaml
fi

ms_now() { date +%s%N; }
# run NAME BIN PROBLEM [--no-plot]: appends "NAME seconds" to $tmp/times
run() {
  local name=$1 bin=$2 file=$3
  shift 3
  local t0 t1
  t0=$(ms_now)
  "$bin" simulate "$file" --out "$tmp/$name" --quiet "$@"
  t1=$(ms_now)
  echo "$name $(((t1 - t0) / 1000))" >> "$tmp/times"
}
for round in $(seq 1 "$rounds"); do
  run old_plot "$old_bin" "$old_problem"
  run new_plot "$new_bin" "$problem"
  run old_noplot "$old_bin" "$old_problem" --no-plot
  run new_noplot "$new_bin" "$problem" --no-plot
  echo "round $round done" >&2
done

# The rtol 1e-9 reference: the same file, BDF, every tolerance x 1e-4, no full-fidelity factor.
. bench/solver_variant.sh
PROBLEM=$problem solver_variant "$tmp" reference bdf 1 1.0e-9 1.0e-12 1.0e-10 1.0e-14
ref=$tmp/reference.yaml
"$new_bin" simulate "$ref" --out "$tmp/reference" --quiet --no-plot

python3 - "$tmp" "$rounds" "$problem" <<'EOF'
import statistics, sys
tmp, rounds, problem = sys.argv[1], int(sys.argv[2]), sys.argv[3]
times = {}
for line in open(f"{tmp}/times"):
    name, us = line.split()
    times.setdefault(name, []).append(int(us) / 1e6)
med = {k: statistics.median(v) for k, v in times.items()}
low = {k: min(v) for k, v in times.items()}
# The median, and the fastest run of each: another tenant of the machine slows some runs of
# either build by half at times, and the fastest run is the one it did not touch.
print(f"## dctcal simulate, whole process, {rounds} alternating rounds (wall s)\n")
print("| command | c3180af median | this build median | ratio | c3180af fastest | this build fastest | ratio |")
print("|---|---|---|---|---|---|---|")
for mode, label in (("plot", "with shift.png (gnuplot)"), ("noplot", "--no-plot")):
    o, n = med[f"old_{mode}"], med[f"new_{mode}"]
    lo, ln = low[f"old_{mode}"], low[f"new_{mode}"]
    print(f"| {label} | {o:.3f} | {n:.3f} | {o / n:.2f} | {lo:.3f} | {ln:.3f} | {lo / ln:.2f} |")
print("\nall runs (s): " + "; ".join(f"{k}: " + " ".join(f"{t:.3f}" for t in v) for k, v in sorted(times.items())))

EOF

echo
echo "## metrics against this build's rtol 1e-9 BDF reference on $problem"
echo
# The last round's runs without the plot (tools/compare_runs.py: the metrics' differences and
# the on-coming hub trace's RMS from the command on). c3180af's counters are those of its last
# integration segment (its bug), and its metrics follow its own definitions, so its differences
# include definition changes.
tools/compare_runs.py "$tmp/reference" "$tmp/old_noplot" "$tmp/new_noplot" "$tmp/reference" \
  --label c3180af --label "this build" --label "reference (rtol 1e-9)"
