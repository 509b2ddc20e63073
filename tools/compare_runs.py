#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Compares `dctcal simulate` output folders against a reference folder of the same problem:
solver counters, the metric differences (shift time, hub speed std, friction loss, stick-slip
count) and the on-coming hub speed trace's RMS difference on the output grid from the shift
command on (grid rows only: an event writes a second row at its time), as
bench/bench_speed_vs_c3180af.sh computes them; with --window S also that RMS per window of S
seconds (results/bench_simulate.md, where the final stage's error grows).

usage: tools/compare_runs.py REFERENCE_DIR RUN_DIR... [--label NAME]... [--window S] [--dt OUTPUT_INTERVAL_S]
"""
import argparse
import csv
import json
import math
import sys


def load(folder, dt):
    with open(f"{folder}/metrics.json") as f:
        metrics = json.load(f)
    with open(f"{folder}/trace.csv") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    ti, hi = head.index("time_s"), head.index("even_hub_speed_rpm")
    trace = {}
    for r in rows[1:]:
        t = float(r[ti])
        k = round(t / dt)
        if abs(t / dt - k) < 1e-6 and metrics["t_command_s"] <= t:
            trace.setdefault(k, float(r[hi]))  # the first row of a grid time
    return metrics, trace


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("reference")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--label", action="append", default=[], help="a run's name in the table, in order (default: its folder)")
    ap.add_argument("--window", type=float, default=0.0, help="also the RMS per window of this many seconds")
    ap.add_argument("--dt", type=float, default=2.0e-4, help="the output interval (default 2e-4 s)")
    a = ap.parse_args()
    ref, ref_tr = load(a.reference, a.dt)
    print("| run | steps | RHS evals | RHS / step | run wall (s) | d shift time (ms) | d hub std (rpm) | d loss (J) | "
          "d stick-slip | hub RMS (rpm) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n, run in enumerate(a.runs):
        m, tr = load(run, a.dt)
        end = min(m["t_end_s"], ref["t_end_s"])
        common = sorted(k for k in tr if k in ref_tr and k * a.dt <= end)
        if not common:
            sys.exit(f"{run}: no grid rows in common with {a.reference}")
        rms = math.sqrt(sum((tr[k] - ref_tr[k]) ** 2 for k in common) / len(common))
        s = m["solver"]
        label = a.label[n] if n < len(a.label) else run
        print(f"| {label} | {s['steps']} | {s['rhs_evals']} | {s['rhs_evals'] / max(1, s['steps']):.2f} | "
              f"{s['wall_time_s']:.3f} | {1e3 * (m['shift_time_s'] - ref['shift_time_s']):+.5f} | "
              f"{m['hub_speed_std_rpm'] - ref['hub_speed_std_rpm']:+.5f} | {m['friction_loss_J'] - ref['friction_loss_J']:+.5f} | "
              f"{m['stick_slip_count'] - ref['stick_slip_count']:+d} | {rms:.5f} |")
        if a.window > 0:
            per = max(1, round(a.window / a.dt))
            for w in range(0, len(common), per):
                seg = common[w:w + per]
                e = math.sqrt(sum((tr[k] - ref_tr[k]) ** 2 for k in seg) / len(seg))
                print(f"|   {seg[0] * a.dt:.2f}-{seg[-1] * a.dt:.2f} s | | | | | | | | | {e:.4f} |")


if __name__ == "__main__":
    main()
