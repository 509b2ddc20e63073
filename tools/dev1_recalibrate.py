#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Prediction at a calibration the vehicle was not measured at (issue 14's check, docs/recalibrate.md):
for every case of the independent plant's development set that has an effect, `dctcal recalibrate
--problem-only` builds the vehicle's problem from two of its shifts (sidecar `stage` removed), and
the third shift (another rise rate and maximum pressure) is replayed through the vehicle's problem
and through the nominal problem, both with the friction law at the life recalibrate identified
(the vehicle's file holds the fitted law there, not at its stage's midpoint), before any fit. The
held-out gap shrink is 1 - gap(vehicle problem) / gap(nominal problem). Writes OUT/report.md,
OUT/cases.csv and each run's folder under OUT/cases/. Pure Python (standard library).

The replay drives the plant with the shift's recorded commands and engine torque (docs/diagnose.md),
so this measures the plant the vehicle's problem describes (friction state, effect, plant factors),
not its controller keys.

usage: python3 tools/dev1_recalibrate.py [--dctcal build/dctcal] [--gap-tool build/tests/test_recalibrate]
           [--problem problems/sedan_dct6.yaml] [--dev ../shared/validation/independent-plant/dev1]
           [--out results/recalibrate_dev1] [--threads 2] [--cases d03,d04,...] [--rotations 1|3] [--reuse]
  --rotations 1: train on shifts 1 and 2, predict shift 3; 3: every shift held out once
  --reuse       score the runs already in OUT/cases/ instead of running them again
"""
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from dev1_common import parse_options, write_atomic


def args_of(argv):
    opts = parse_options(argv, {"--dctcal": "build/dctcal", "--gap-tool": "build/tests/test_recalibrate",
            "--problem": "problems/sedan_dct6.yaml", "--dev": "../shared/validation/independent-plant/dev1",
            "--out": "results/recalibrate_dev1", "--threads": "2", "--cases": "", "--rotations": "1",
            "--reuse": False}, __doc__, "dev1_recalibrate.py")
    if opts["--rotations"] not in ("1", "3"):
        sys.exit("dev1_recalibrate.py: --rotations takes 1 or 3")
    return opts



def stageless(case_dir, names, into):
    """Copies of the named shifts with `stage` removed from each sidecar."""
    paths = []
    for name in names:
        shutil.copyfile(os.path.join(case_dir, name + ".csv"), os.path.join(into, name + ".csv"))
        side = json.load(open(os.path.join(case_dir, name + ".json"), encoding="utf-8"))
        side.pop("stage", None)
        json.dump(side, open(os.path.join(into, name + ".json"), "w", encoding="utf-8"), indent=1)
        paths.append(os.path.join(into, name + ".csv"))
    return paths


def gap(tool, problem, life_km, csv_path):
    """The held-out shift's gap with problem's friction law at life_km (the vehicle's identified life)."""
    out = subprocess.run([tool, "--gap", problem, repr(float(life_km)), csv_path], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"gap of {csv_path} on {problem}: {out.stderr.strip()}")
    return float(out.stdout.split()[-1])


def run_one(o, case, train, held, run_dir):
    tmp = tempfile.mkdtemp(prefix="dev1_recal_")
    try:
        train_csv = stageless(os.path.join(o["--dev"], case), train, tmp)
        held_csv = stageless(os.path.join(o["--dev"], case), [held], tmp)[0]
        if not o["--reuse"]:
            shutil.rmtree(run_dir, ignore_errors=True)
            cmd = [o["--dctcal"], "recalibrate", o["--problem"], *train_csv, "--out", run_dir, "--problem-only",
                   "--threads", o["--threads"], "--quiet"]
            t0 = time.monotonic()
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"}
            wall = time.monotonic() - t0
        else:
            wall = float("nan")
        rep = json.load(open(os.path.join(run_dir, "recalibration.json"), encoding="utf-8"))
        stage = rep["stage"]
        # Both problems at the life recalibrate identified: the vehicle's file holds the fitted law
        # there (docs/recalibrate.md), not at its stage's midpoint.
        g_nom = gap(o["--gap-tool"], o["--problem"], rep["life_km"], held_csv)
        g_veh = gap(o["--gap-tool"], os.path.join(run_dir, "problem.yaml"), rep["life_km"], held_csv)
        return {"stage": stage, "life_km": rep["life_km"], "effect": rep["effect"], "gap_nominal": g_nom,
                "gap_vehicle": g_veh, "shrink": 1.0 - g_veh / g_nom if g_nom > 0 else float("nan"), "wall_s": wall}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main():
    o = args_of(sys.argv)
    cases = json.load(open(os.path.join(o["--dev"], "cases.json"), encoding="utf-8"))
    chosen = [c for c in sorted(cases) if cases[c]["class"] != "none"]
    if o["--cases"]:
        chosen = [c for c in chosen if c in o["--cases"].split(",")]
    shifts = ["shift1", "shift2", "shift3"]
    rotations = [2] if o["--rotations"] == "1" else [2, 0, 1]
    os.makedirs(os.path.join(o["--out"], "cases"), exist_ok=True)
    rows = []
    for case in chosen:
        for h in rotations:
            held = shifts[h]
            train = [s for s in shifts if s != held]
            run_dir = os.path.join(o["--out"], "cases", f"{case}_{held}")
            res = run_one(o, case, train, held, run_dir)
            res.update({"case": case, "class": cases[case]["class"], "truth_stage": cases[case]["stage"],
                        "held_out": held})
            rows.append(res)
            print(f"{case} held out {held}: " + (res["error"] if "error" in res else
                  f"stage {res['stage']} effect {res['effect']} gap {res['gap_nominal']:.2f} -> "
                  f"{res['gap_vehicle']:.2f} shrink {res['shrink']:.2f} ({res['wall_s']:.0f} s)"), flush=True)
    keys = ["case", "class", "held_out", "truth_stage", "stage", "life_km", "effect", "gap_nominal", "gap_vehicle",
            "shrink", "wall_s", "error"]
    with open(os.path.join(o["--out"], "cases.csv.tmp"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    os.replace(os.path.join(o["--out"], "cases.csv.tmp"), os.path.join(o["--out"], "cases.csv"))
    ok = [r for r in rows if "error" not in r]
    shrinks = [r["shrink"] for r in ok]
    med = statistics.median(shrinks) if shrinks else float("nan")
    lines = ["# Prediction of a held-out shift by the vehicle's problem (dev1)", "",
             "Made by `" + " ".join(["python3", "tools/dev1_recalibrate.py"] + sys.argv[1:]) + "` (docs/recalibrate.md).",
             "", f"Cases with an effect: {len(chosen)}; runs: {len(rows)} ({len(rows) - len(ok)} failed). "
             f"**Median held-out gap shrink {med:.2f}** (issue 14's target: >= 0.5); "
             f"{sum(1 for s in shrinks if s > 0)} of {len(shrinks)} runs predict the held-out shift better than "
             "the nominal problem.", "",
             "| case | class | held out | stage (truth) | stage | life km | effect named | gap nominal | "
             "gap vehicle | shrink |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case']} | {r['class']} | {r['held_out']} | {r['truth_stage']} | failed: "
                         f"{r['error']} | | | | | |")
        else:
            lines.append(f"| {r['case']} | {r['class']} | {r['held_out']} | {r['truth_stage']} | {r['stage']} | "
                         f"{r['life_km']:.0f} | {r['effect']} | {r['gap_nominal']:.2f} | {r['gap_vehicle']:.2f} | "
                         f"{r['shrink']:.2f} |")
    write_atomic(os.path.join(o["--out"], "report.md"), "\n".join(lines) + "\n")
    print(f"median shrink {med:.2f} over {len(shrinks)} runs; wrote {o['--out']}/report.md")


if __name__ == "__main__":
    main()
