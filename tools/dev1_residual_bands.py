#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Where a diagnosed case's misfit lives in frequency (issue 12): from a case's overlay.dat
(results/diagnose_dev1/cases/dNN/overlay.dat: the last shift, measured, nominal and the
nuisance-only fit), the fitted-minus-measured residual of the engine, even-hub and drum speeds
in noise units, three ways: low-passed at 30 Hz (what the diagnosis scores), low-passed at 3 Hz
(the slow trend), and the phase-free difference of the 3-30 Hz band's RMS over 125 ms windows
(what a judder-phase-tolerant residual would score). The noise is the second difference before
the shift (as src/diagnose/replay.c estimates it). Pure Python (standard library).

usage: python3 tools/dev1_residual_bands.py [--dir results/diagnose_dev1/cases] d02 d16 ...
"""
import math
import sys


def biquad(x, b0, b1, b2, a1, a2):
    y, x1, x2, y1, y2 = [], 0.0, 0.0, 0.0, 0.0
    for v in x:
        o = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        x2, x1, y2, y1 = x1, v, y1, o
        y.append(o)
    return y


def lowpass(x, fs, f0):
    w = 2 * math.pi * f0 / fs
    al, cw = math.sin(w) / (2 * 0.7071), math.cos(w)
    a0 = 1 + al
    return biquad(x, (1 - cw) / 2 / a0, (1 - cw) / a0, (1 - cw) / 2 / a0, -2 * cw / a0, (1 - al) / a0)


def highpass(x, fs, f0):
    w = 2 * math.pi * f0 / fs
    al, cw = math.sin(w) / (2 * 0.7071), math.cos(w)
    a0 = 1 + al
    return biquad(x, (1 + cw) / 2 / a0, -(1 + cw) / a0, (1 + cw) / 2 / a0, -2 * cw / a0, (1 - al) / a0)


def rms(v):
    return math.sqrt(sum(q * q for q in v) / len(v)) if v else 0.0


# overlay.dat columns: t, engine meas, hub meas, engine nominal, hub nominal, engine fitted,
# hub fitted, drum meas, drum nominal, drum fitted
CHANNELS = {"engine": (1, 5), "even hub": (2, 6), "drum": (7, 9)}


def case(path):
    rows = [list(map(float, line.split())) for line in open(path) if line.strip() and not line.startswith("#")]
    t = [r[0] for r in rows]
    fs = 1.0 / (t[1] - t[0])
    out = []
    for name, (mi, fi) in CHANNELS.items():
        m, f = [r[mi] for r in rows], [r[fi] for r in rows]
        before = int(0.25 * fs)  # the record's first 0.25 s lie before the command
        d2 = [m[i + 1] - 2 * m[i] + m[i - 1] for i in range(1, before)]
        sigma = max(math.sqrt(sum(q * q for q in d2) / len(d2) / 6), 0.5)
        d = [a - b for a, b in zip(f, m)]
        skip = int(0.02 * fs)
        lp30, lp3 = lowpass(d, fs, 30)[skip:], lowpass(d, fs, 3)[skip:]
        band = lambda s: lowpass(highpass([q - s[0] for q in s], fs, 3), fs, 30)
        bm, bf = band(m), band(f)
        w = int(0.125 * fs)
        n = len(t) // w
        env = [rms(bf[i * w:(i + 1) * w]) - rms(bm[i * w:(i + 1) * w]) for i in range(n)]
        out.append(f"{name}: noise {sigma:.2f} rpm, 30 Hz {rms(lp30) / sigma:.1f}, 3 Hz {rms(lp3) / sigma:.1f}, "
                   f"3-30 Hz envelope {rms(env) / sigma:.1f}")
    return out


def main(argv):
    folder = "results/diagnose_dev1/cases"
    if len(argv) > 2 and argv[1] == "--dir":
        folder, argv = argv[2], [argv[0]] + argv[3:]
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) > 1 else 2
    for c in argv[1:]:
        print(c + ": " + "; ".join(case(f"{folder}/{c}/overlay.dat")))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
