#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Identifies the friction state of every case of the independent plant's development set with
the sidecars' `stage` removed, and scores the identified stage against the labels
(docs/identify.md, "Independent-plant scores"). Writes OUT/report.md, OUT/cases.csv and each
case's identify.json, identify.md and friction.png under OUT/cases/. Pure Python (standard
library).

usage: python3 tools/dev1_identify.py [--dctcal build/dctcal] [--problem problems/sedan_dct6.yaml]
           [--dev ../shared/validation/independent-plant/dev1] [--out results/identify_dev1]
           [--threads 2] [--cases d01,d03,...] [--reuse]
  --cases   only these cases
  --reuse   score the results already in OUT/cases/ instead of running them again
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
    opts = parse_options(argv, {"--dctcal": "build/dctcal", "--problem": "problems/sedan_dct6.yaml",
            "--dev": "../shared/validation/independent-plant/dev1", "--out": "results/identify_dev1",
            "--threads": "2", "--cases": "", "--reuse": False}, __doc__, "dev1_identify.py")
    return opts



def stageless_copy(case_dir, into):
    """The case's shifts with `stage` removed from every sidecar (the identify input)."""
    paths = []
    for name in sorted(os.listdir(case_dir)):
        if name.endswith(".csv"):
            shutil.copyfile(os.path.join(case_dir, name), os.path.join(into, name))
            side = json.load(open(os.path.join(case_dir, name[:-4] + ".json"), encoding="utf-8"))
            side.pop("stage", None)
            write_atomic(os.path.join(into, name[:-4] + ".json"), json.dumps(side))
            paths.append(os.path.join(into, name))
    return paths


def run_case(o, cid, out_dir):
    with tempfile.TemporaryDirectory() as tmp:
        paths = stageless_copy(os.path.join(o["--dev"], cid), tmp)
        t0 = time.monotonic()
        r = subprocess.run([o["--dctcal"], "identify", o["--problem"], *paths, "--out", out_dir,
                            "--threads", o["--threads"], "--quiet"], capture_output=True, text=True)
        wall = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit(f"dev1_identify.py: {cid}: dctcal identify failed ({r.returncode}): {r.stderr.strip()}")
    write_atomic(os.path.join(out_dir, "wall_s.txt"), f"{wall:.1f}\n")


def main():
    o = args_of(sys.argv)
    labels = json.load(open(os.path.join(o["--dev"], "cases.json"), encoding="utf-8"))
    chosen = [c for c in sorted(labels) if not o["--cases"] or c in o["--cases"].split(",")]
    os.makedirs(os.path.join(o["--out"], "cases"), exist_ok=True)
    rows = []
    for cid in chosen:
        out_dir = os.path.join(o["--out"], "cases", cid)
        if not o["--reuse"]:
            os.makedirs(out_dir, exist_ok=True)
            print(f"{cid} ...", file=sys.stderr, flush=True)
            run_case(o, cid, out_dir)
        j = json.load(open(os.path.join(out_dir, "identify.json"), encoding="utf-8"))
        wall = float(open(os.path.join(out_dir, "wall_s.txt"), encoding="utf-8").read())
        lab = labels[cid]
        rows.append({"case": cid, "class": lab["class"], "effects": ";".join(lab["effects"]) or "-",
                     "true_stage": lab["stage"], "stage": j["stage"], "right": j["stage"] == lab["stage"],
                     "life_km": j["life_km"]["value"], "life_low_km": j["life_km"]["low"],
                     "life_high_km": j["life_km"]["high"], "mu_s": j["mu_s"]["value"],
                     "mu_s_low": j["mu_s"]["low"], "mu_s_high": j["mu_s"]["high"],
                     "gradient_per_mps": j["gradient_per_mps"]["value"], "reference_stage": j["reference_stage"],
                     "engine_torque": j["nuisance"]["engine_torque"],
                     "level_torque_corr": j["friction_level_correlation"]["engine_torque"],
                     "gap": j["gap"], "simulations": j["simulations"], "wall_s": wall})
    fields = list(rows[0].keys())
    with open(os.path.join(o["--out"], "cases.csv.tmp"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    os.replace(os.path.join(o["--out"], "cases.csv.tmp"), os.path.join(o["--out"], "cases.csv"))
    right = sum(r["right"] for r in rows)
    version = subprocess.run([o["--dctcal"], "--version"], capture_output=True, text=True).stdout.strip()
    lines = ["# dctcal identify on the independent plant's dev1 cases (stage removed from every sidecar)", "",
             f"Made by `python3 tools/dev1_identify.py --out {o['--out']}` ({version}, "
             f"{o['--problem']}, --threads {o['--threads']}, fast fidelity, the default fit budget).", "",
             f"**Stage named right: {right}/{len(rows)} = {right / len(rows):.2f}.** "
             f"Median wall time per case {statistics.median(r['wall_s'] for r in rows):.0f} s "
             f"(max {max(r['wall_s'] for r in rows):.0f} s; other jobs may have shared the 2 cores).", "",
             "| case | class | injected | true stage | identified | life km (95 %) | mu_s (95 %) | gradient 1/(m/s) "
             "| engine torque factor | corr(level, torque) | gap |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = "" if r["right"] else " **(wrong)**"
        lines.append(f"| {r['case']} | {r['class']} | {r['effects']} | {r['true_stage']} | {r['stage']}{mark} | "
                     f"{r['life_km']:.0f} ({r['life_low_km']:.0f}..{r['life_high_km']:.0f}) | "
                     f"{r['mu_s']:.4f} ({r['mu_s_low']:.4f}..{r['mu_s_high']:.4f}) | {r['gradient_per_mps']:.5f} | "
                     f"{r['engine_torque']:.3f} | {r['level_torque_corr']:+.2f} | {r['gap']:.2f} |")
    by_class = {}
    for r in rows:
        by_class.setdefault(r["class"], []).append(r["right"])
    lines += ["", "| class | right / cases |", "|---|---|"]
    for k in sorted(by_class):
        lines.append(f"| {k} | {sum(by_class[k])}/{len(by_class[k])} |")
    write_atomic(os.path.join(o["--out"], "report.md"), "\n".join(lines) + "\n")
    print(f"stage right {right}/{len(rows)}")


if __name__ == "__main__":
    main()
