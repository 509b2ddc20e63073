#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Diagnoses every case of the independent plant's development set and scores the verdicts
against its labels (docs/diagnose.md, "Independent-plant scores"). Writes OUT/report.md,
OUT/cases.csv and each case's diagnosis under OUT/cases/ (diagnosis.json, report.md,
overlay.png). Pure Python (standard library), like tools/engine_map.py.

usage: python3 tools/dev1_diagnose.py [--dctcal build/dctcal] [--problem problems/sedan_dct6.yaml]
           [--dev ../shared/validation/independent-plant/dev1] [--out results/diagnose_dev1]
           [--threads 2] [--refit N] [--cases d01,d03,...] [--reuse]
  --refit   passed to dctcal diagnose (default 3, its own default; 0: off; docs/diagnose.md
            "Re-fitted joint fit")
  --cases   only these cases (e.g. to time a few on an idle machine)
  --reuse   score the diagnoses already in OUT/cases/ instead of running them again
"""
import csv
import json
import os
import statistics
import subprocess
import sys
import time

from dev1_common import parse_options, write_atomic

# The library's hypotheses grouped into the effect families (cases.json's classes).
FAMILY = {
    "hydraulic_lag": "hydraulic", "pressure_overshoot": "hydraulic",
    "kiss_offset": "kiss", "oncoming_kiss_offset": "kiss",
    "clutch_drag": "drag", "gear_backlash": "backlash", "firing_pulsation": "pulsation",
    "sensor_delay": "sensor", "thermal_friction": "temperature",
    "none": "none", "unknown": "unknown",
}
FAMILIES = ["none", "hydraulic", "kiss", "drag", "backlash", "pulsation", "sensor", "temperature", "unknown"]


def args_of(argv):
    opts = parse_options(argv, {"--dctcal": "build/dctcal", "--problem": "problems/sedan_dct6.yaml",
            "--dev": "../shared/validation/independent-plant/dev1", "--out": "results/diagnose_dev1",
            "--threads": "2", "--refit": "3", "--cases": "", "--reuse": False}, __doc__, "dev1_diagnose.py")
    return opts



def run_case(o, case, out_dir):
    shifts = [os.path.join(o["--dev"], case, f"shift{k}.csv") for k in (1, 2, 3)]
    cmd = [o["--dctcal"], "diagnose", o["--problem"], *shifts, "--out", out_dir, "--quiet",
           "--threads", o["--threads"], "--refit", o["--refit"]]
    start = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - start
    if done.returncode != 0:
        sys.exit(f"dev1_diagnose.py: {' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()}")
    write_atomic(os.path.join(out_dir, "wall_s.txt"), f"{wall:.1f}\n")
    return wall


def verdict_family(d):
    return FAMILY.get(d["effect"], d["effect"])


def correct(truth_class, d):
    """A single effect: its family named (or in the verdict's class); two effects: one of them;
    out-of-library: unknown; none: none."""
    fam = verdict_family(d)
    classes = {FAMILY.get(n.strip(), n.strip()) for n in d.get("same_class", "").split(",") if n.strip()}
    named = {fam} | classes if fam not in ("none", "unknown") else {fam}
    if "+" in truth_class:
        return bool(named & set(truth_class.split("+")))
    return truth_class in named


def main():
    o = args_of(sys.argv)
    labels = json.load(open(os.path.join(o["--dev"], "cases.json"), encoding="utf-8"))
    cases_dir = os.path.join(o["--out"], "cases")
    os.makedirs(cases_dir, exist_ok=True)
    rows = []
    wanted = [c for c in o["--cases"].split(",") if c] or sorted(labels)
    for case in wanted:
        if case not in labels:
            sys.exit(f"dev1_diagnose.py: --cases: no case '{case}' in {o['--dev']}/cases.json")
        out_dir = os.path.join(cases_dir, case)
        if not o["--reuse"]:
            print(f"dev1_diagnose.py: {case} ...", file=sys.stderr, flush=True)
            run_case(o, case, out_dir)
        d = json.load(open(os.path.join(out_dir, "diagnosis.json"), encoding="utf-8"))
        wall_path = os.path.join(out_dir, "wall_s.txt")
        wall = float(open(wall_path).read()) if os.path.exists(wall_path) else float("nan")
        truth = labels[case]["class"]
        rows.append({"case": case, "truth": truth, "stage": labels[case]["stage"],
                     "injected": "; ".join(labels[case]["effects"]), "verdict": d["effect"],
                     "family": verdict_family(d), "same_class": d["same_class"], "correct": correct(truth, d),
                     "confidence": d["confidence"], "parameters": json.dumps(d["parameters"], sort_keys=True),
                     "gap_before": d["gap_before"], "gap_nuisance": d["gap_nuisance"], "gap_after": d["gap_after"],
                     "shrink": d["shrink_fraction"], "effect_share": d["effect_share"],
                     "excess": d["generalisation_excess"], "scatter": d["scatter_gap"],
                     "nuisance": d["nuisance"], "wall_s": wall, "simulations": d["simulations"]})
    write_outputs(o, rows)


def ratio(a, b):
    return f"{a}/{b} = {a / b:.2f}" if b else "0/0"


def write_outputs(o, rows):
    single = [r for r in rows if r["truth"] not in ("none", "unknown") and "+" not in r["truth"]]
    nones = [r for r in rows if r["truth"] == "none"]
    unknowns = [r for r in rows if r["truth"] == "unknown"]
    twos = [r for r in rows if "+" in r["truth"]]
    named_ok = [r for r in single + twos if r["correct"]]
    top1 = sum(r["correct"] for r in single)
    false_alarms = sum(not r["correct"] for r in nones)
    unknown_ok = sum(r["correct"] for r in unknowns)
    median_shrink = statistics.median([r["shrink"] for r in named_ok]) if named_ok else float("nan")
    load = os.getloadavg()[0]
    walls = [r["wall_s"] for r in rows]
    lines = ["# Diagnosis on the independent plant's development cases (dev1)", "",
             f"Made by `{' '.join(['python3', 'tools/dev1_diagnose.py'] + sys.argv[1:])}` (every case diagnosed "
             f"with `{o['--dctcal']} diagnose {o['--problem']} dNN/shift1.csv dNN/shift2.csv dNN/shift3.csv "
             f"--threads {o['--threads']} --refit {o['--refit']}`, "
             "fast fidelity, "
             "3 cross-validation folds) on this 2-core machine. The diagnoser is not told the labels "
             "(`cases.json`); they only score the verdicts. Targets are the issue's. "
             f"Load average when the report was written: {load:.1f} (wall times grow with it).", "",
             "| score | value | target |", "|---|---|---|",
             f"| single-effect top-1 (family named, or in the verdict's class) | {ratio(top1, len(single))} | >= 0.85 |",
             f"| `none` false alarms | {ratio(false_alarms, len(nones))} | <= 0.10 |",
             f"| out-of-library called `unknown` | {ratio(unknown_ok, len(unknowns))} | >= 0.70 |",
             f"| two-effect cases naming at least one | {ratio(sum(r['correct'] for r in twos), len(twos))} | all |",
             f"| median shrink (nominal -> verdict, held out) on correctly named | {median_shrink:.2f} | >= 0.7 |",
             f"| wall time per 3-shift case | median {statistics.median(walls):.0f} s, max {max(walls):.0f} s | <= 120 s |",
             "", "## Confusion matrix (rows: the injected class; columns: the verdict's family)", ""]
    classes = sorted({r["truth"] for r in rows}, key=lambda c: FAMILIES.index(c) if c in FAMILIES else 99)
    lines.append("| truth \\ verdict | " + " | ".join(FAMILIES) + " |")
    lines.append("|---|" + "---|" * len(FAMILIES))
    for c in classes:
        counts = [sum(1 for r in rows if r["truth"] == c and r["family"] == f) for f in FAMILIES]
        lines.append(f"| {c} | " + " | ".join(str(n) if n else "." for n in counts) + " |")
    lines += ["", "## Every case", "",
              "Gaps are normalised (RMS residual / the channel's noise): `nominal` before any fit, `nuisance` the "
              "nuisance-only model held out, `after` the verdict's hypothesis held out. Shrink = 1 - after / "
              "nominal; share = 1 - after / nuisance (the effect's own part). Excess: how much worse the "
              "nuisance-only model predicts a held-out shift than it fits its training shifts, with its standard "
              "error (the none/unknown test, docs/diagnose.md).", "",
              "| case | stage | injected | verdict (class) | ok | confidence | parameters | nominal | nuisance | after "
              "| shrink | share | excess ± se | wall s |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        verdict = r["verdict"] + (f" ({r['same_class']})" if r["same_class"] else "")
        lines.append(f"| {r['case']} | {r['stage']} | {r['injected']} | {verdict} | {'yes' if r['correct'] else 'no'} | "
                     f"{r['confidence']:.2f} | {r['parameters']} | {r['gap_before']:.1f} | {r['gap_nuisance']:.1f} | "
                     f"{r['gap_after']:.1f} | {r['shrink']:.2f} | {r['effect_share']:.2f} | "
                     f"{r['excess']:.1f} ± {r['scatter']:.1f} | {r['wall_s']:.0f} |")
    keys = list(rows[0]["nuisance"].keys()) if rows else []
    lines += ["", "## Fitted nuisance parameters (factor on the nominal value, the verdict's fit)", "",
              "| case | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for r in rows:
        lines.append(f"| {r['case']} | " + " | ".join(f"{r['nuisance'][k]:.3f}" for k in keys) + " |")
    write_atomic(os.path.join(o["--out"], "report.md"), "\n".join(lines) + "\n")
    fields = [k for k in rows[0] if k != "nuisance"] + keys if rows else []
    tmp = os.path.join(o["--out"], "cases.csv.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in rows:
            w.writerow([r[k] for k in fields if k in r] + [r["nuisance"][k] for k in keys])
    os.replace(tmp, os.path.join(o["--out"], "cases.csv"))
    print(f"dev1_diagnose.py: wrote {o['--out']}/report.md and cases.csv", file=sys.stderr)


if __name__ == "__main__":
    main()
