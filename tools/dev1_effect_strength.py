#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""How strong each dev1 case's injected effect is in the measured data itself, without any
model: every case's shifts against the healthy (`none`) case of the same life stage, recorded
at the same operating points by the same independent plant. Per shift and speed channel, the
RMS of the sample-wise difference and of its 20 ms means (which removes most of the 3 rpm
recorder noise: two noisy records differ by about 4.2 rpm RMS sample-wise, about 1 rpm in 20 ms
means). A case whose 20 ms difference is at the noise level carries no trace any model could
read; one far above it should be diagnosable. Writes OUT (default
results/diagnose_dev1/effect_strength.md). Pure Python (standard library).

usage: python3 tools/dev1_effect_strength.py [--dev ../shared/validation/independent-plant/dev1]
           [--out results/diagnose_dev1/effect_strength.md]
"""
import csv
import json
import math
import os
import sys

from dev1_common import parse_options, write_atomic

CHANNELS = ["engine_speed_rpm", "drum_speed_rpm", "odd_hub_speed_rpm", "even_hub_speed_rpm",
            "output_shaft_speed_rpm"]
WINDOW = 20  # samples: 20 ms at the recordings' 1 kHz


def load(path):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in CHANNELS + ["time_s"]}


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


def difference(a, b):
    """Sample-wise and 20 ms-mean RMS differences of two records on the same time grid."""
    n = min(len(a["time_s"]), len(b["time_s"]))
    if any(abs(a["time_s"][i] - b["time_s"][i]) > 1e-9 for i in range(n)):
        sys.exit("dev1_effect_strength.py: two records are not on the same time grid")
    out = {}
    for ch in CHANNELS:
        d = [a[ch][i] - b[ch][i] for i in range(n)]
        means = [sum(d[i:i + WINDOW]) / WINDOW for i in range(0, n - WINDOW + 1, WINDOW)]
        out[ch] = (rms(d), rms(means))
    return out


def main(argv):
    o = parse_options(argv, {"--dev": "../shared/validation/independent-plant/dev1",
                             "--out": "results/diagnose_dev1/effect_strength.md"}, __doc__,
                      "dev1_effect_strength.py")
    with open(os.path.join(o["--dev"], "cases.json"), encoding="utf-8") as f:
        cases = json.load(f)
    healthy = {}
    for name, c in sorted(cases.items()):
        if c["class"] == "none":
            healthy.setdefault(c["stage"], name)
    lines = ["# How strong each dev1 effect is in the measured data", "",
             "Made by `python3 tools/dev1_effect_strength.py`. Every case's measured shifts against the "
             "healthy case of its stage (" + ", ".join(f"{s}: {n}" for s, n in sorted(healthy.items())) +
             "), recorded by the same independent plant at the same operating points; no model enters. "
             "Each cell: the largest over the five speed channels of the RMS difference of 20 ms means "
             "(rpm; recorder noise alone gives about 1 rpm: 3 rpm per sample, two records, 20 samples), "
             "then the largest sample-wise RMS difference (noise alone: about 4.2 rpm; it keeps what "
             "20 ms means average out, a firing pulsation), each with its channel.", "",
             "| case | class | stage | shift 1 | shift 2 | shift 3 |", "|---|---|---|---|---|---|"]
    for name, c in sorted(cases.items()):
        ref = healthy.get(c["stage"])
        if ref is None or ref == name:
            continue
        cells = []
        for s in (1, 2, 3):
            a = load(os.path.join(o["--dev"], name, f"shift{s}.csv"))
            b = load(os.path.join(o["--dev"], ref, f"shift{s}.csv"))
            d = difference(a, b)
            slow = max(CHANNELS, key=lambda k: d[k][1])
            fast = max(CHANNELS, key=lambda k: d[k][0])
            cells.append(f"{d[slow][1]:.0f} ({slow.replace('_speed_rpm', '')}); "
                         f"{d[fast][0]:.0f} ({fast.replace('_speed_rpm', '')})")
        lines.append(f"| {name} | {c['class']} | {c['stage']} | " + " | ".join(cells) + " |")
    write_atomic(o["--out"], "\n".join(lines) + "\n")
    print(f"dev1_effect_strength.py: wrote {o['--out']}")


if __name__ == "__main__":
    main(sys.argv)
