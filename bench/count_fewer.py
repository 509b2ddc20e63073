#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Simulations per table entry and every row's cost of two `dctcal calibrate` runs
(bench/bench_fewer.sh): reads each run's evaluations.sqlite and calibration.csv.
usage: count_fewer.py ON_DIR OFF_DIR [fast|full]   (the fidelity whose cost noise counts as equal; default fast)"""
import csv
import os
import sqlite3
import sys


def sims(d):
    """search simulations per search label, and re-checks per entry, from the store (none
    when the folder has no store, e.g. the committed calibration/ tables)"""
    if not os.path.exists(f"{d}/evaluations.sqlite"):
        return {}, {}
    con = sqlite3.connect(f"{d}/evaluations.sqlite")
    search, recheck = {}, {}
    for stage, n in con.execute("select stage, count(*) from evals group by stage"):
        key = stage.split("@")[0]
        if stage.endswith("#recheck"):
            recheck[key] = recheck.get(key, 0) + n
        else:  # "<key>@fast" or "<key>@full": the search (the bench runs --no-verify)
            search[key] = search.get(key, 0) + n
    return search, recheck


def rows(d):
    with open(f"{d}/calibration.csv") as f:
        lines = [l for l in f if not l.startswith("#")]
    return list(csv.DictReader(lines))


def main():
    on, off = sys.argv[1], sys.argv[2]
    noise = NOISE_BY_FIDELITY[sys.argv[3] if len(sys.argv) > 3 else "fast"]
    s_on, r_on = sims(on)
    s_off, r_off = sims(off)
    keys = sorted(set(s_on) | set(s_off))
    print("| search (store key) | sims on | sims off |")
    print("|---|---|---|")
    for k in keys:
        print(f"| {k} | {s_on.get(k, 0)} | {s_off.get(k, 0)} |")
    ton, toff = sum(s_on.values()), sum(s_off.values())
    rton, rtoff = sum(r_on.values()), sum(r_off.values())
    print()
    print(f"searches: on {len(s_on)}, off {len(s_off)}")
    print(f"search simulations: on {ton}, off {toff}, ratio {toff / max(ton, 1):.2f}x")
    print(f"smoothing re-checks: on {rton}, off {rtoff}")
    print(f"total simulations: on {ton + rton}, off {toff + rtoff}, ratio {(toff + rtoff) / max(ton + rton, 1):.2f}x")
    ron, roff = rows(on), rows(off)
    print()
    print("| row | cost on | cost off | on - off | on <= off (within noise) |")
    print("|---|---|---|---|---|")
    worse = better = 0
    col = "cost"
    for a, b in zip(ron, roff):
        where = a["stage"] or a["life_km"] + " km"
        name = f"{a['kind']} {a['input_torque_nm']} N m {where}"
        ca, cb = float(a[col]), float(b[col])
        ok = ca <= cb * (1 + noise)
        worse += not ok
        better += ca < cb * (1 - noise)
        print(f"| {name} | {ca:.6f} | {cb:.6f} | {ca - cb:+.6f} | {'yes' if ok else 'NO'} |")
    print()
    print(f"rows: {len(ron)}; beyond the noise ({noise:g} relative): {worse} worse than off, {better} better")
    print(f"summed cost: on {sum(float(a[col]) for a in ron):.6f}, off {sum(float(b[col]) for b in roff):.6f}")


# the default calibration.cost_noise_rel per fidelity (dct_calib_cost_noise_rel,
# results/bench_calibrate.md "Cost noise")
NOISE_BY_FIDELITY = {"fast": 2.3e-5, "full": 1.6e-4}

if __name__ == "__main__":
    main()
