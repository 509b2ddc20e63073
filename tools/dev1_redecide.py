#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Re-decides the committed dev1 diagnoses offline without the "lowers the pooled held-out gap"
condition of the naming rule (docs/diagnose.md section 5): a candidate is named when its held-out
evidence passes the chi-squared test at 0.05 for the parameters it adds and it removes at least
25 % of one block; the strongest evidence wins. Prints each case's verdict before and after.
usage: tools/dev1_redecide.py [DIR]   (default results/diagnose_dev1)"""
import glob
import json
import sys

CRIT = {1: 3.841458820694124, 2: 5.991464547107979}  # chi2 upper 0.05 quantiles, 1 and 2 dof


def added(r):
    return 2 if r["effect"] == "sensor_delay" else len(r["parameters"])


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "results/diagnose_dev1"
    for path in sorted(glob.glob(f"{root}/cases/d*/diagnosis.json")):
        d = json.load(open(path))
        named = [r for r in d["ranking"] if r["effect"] != "none" and r["evidence"] > CRIT.get(added(r), 1e300)
                 and r["block_share"] >= 0.25]
        after = max(named, key=lambda r: r["evidence"])["effect"] if named else "(no effect named)"
        print(f"{path.split('/')[-2]}  {d['effect']:22s} -> {after}")


if __name__ == "__main__":
    main()
