#!/usr/bin/env python3
"""Sensitivity of the final-stage metrics to the damping (issue 11, item 4): the paper's 3x3
levels at the final stage with every damping coefficient scaled by 0.5, 1 and 1.5
(`--damping-scale`, docs/model.md 2.5), in the default control mode. Writes a Markdown report.

usage: bench/damping_sensitivity.py BIN PROBLEM OUT.md [--shift-control MODE]
Runs 27 full-fidelity simulations (about 40 s on the 2-core machine)."""
import json, os, subprocess, sys, tempfile

RATES = [10, 20, 35]
PRESSURES = [4.0, 5.5, 7.0]
SCALES = [0.5, 1.0, 1.5]
KEYS = [("shift_time_s", "shift time s", 3), ("hub_speed_std_rpm", "std rpm", 1),
        ("stick_slip_count", "stick-slips", 0), ("friction_loss_J", "loss J", 0),
        ("self_excitation_rpm", "self-exc. rpm", 1), ("shuffle_rpm", "shuffle rpm", 1),
        ("mesh_dynamic_factor_max", "mesh factor", 2)]


def metrics(binary, problem, mode, rate, p, scale, out):
    cmd = [binary, "simulate", problem, "--stage", "final", "--rise-rate", str(rate), "--max-pressure", str(p),
           "--damping-scale", str(scale), "--out", out, "--no-plot", "--quiet"]
    if mode:
        cmd += ["--shift-control", mode]
    subprocess.run(cmd, check=True)
    return json.load(open(os.path.join(out, "metrics.json")))


def cell(m, key, d):
    v = m.get(key)
    if v is None:
        return "—"
    return f"{v:.{d}f}" if d else str(int(round(v)))


def main():
    args = sys.argv[1:]
    if len(args) < 3 or args[0] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if args and args[0] in ("-h", "--help") else 2)
    binary, problem, out_md = args[:3]
    mode = args[4] if len(args) > 4 and args[3] == "--shift-control" else None
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rate in RATES:
            for p in PRESSURES:
                for s in SCALES:
                    res[(rate, p, s)] = metrics(binary, problem, mode, rate, p, s, os.path.join(tmp, f"{rate}_{p}_{s}"))
    made = f"bench/damping_sensitivity.py build/dctcal {problem} {out_md}" + (f" --shift-control {mode}" if mode else "")
    lines = [f"# Final-stage metrics under ±50 % damping" + (f" ({mode} mode)" if mode else " (default mode)"), "",
             f"Made by `{made}`: the paper's 3×3 levels at the final stage, every damping coefficient",
             "(shafts, meshes, bearings; docs/model.md §2.5) scaled by 0.5, 1 and 1.5. Each cell: 0.5× / 1× / 1.5×.",
             "A shift that does not synchronise shows —.", ""]
    lines.append("| bar/s | p_max bar | sync | " + " | ".join(k[1] for k in KEYS) + " |")
    lines.append("|---|---|---|" + "---|" * len(KEYS))
    worst = {k[0]: 0.0 for k in KEYS}
    for rate in RATES:
        for p in PRESSURES:
            ms = [res[(rate, p, s)] for s in SCALES]
            sync = "/".join("y" if m["synchronised"] else "**n**" for m in ms)
            cells = []
            for key, _, d in KEYS:
                cells.append(" / ".join(cell(m, key, d) for m in ms))
                v = [m.get(key) for m in ms]
                if all(x is not None for x in v) and v[1]:
                    worst[key] = max(worst[key], max(abs(v[0] - v[1]), abs(v[2] - v[1])) / abs(v[1]))
            lines.append(f"| {rate} | {p} | {sync} | " + " | ".join(cells) + " |")
    lines += ["", "Largest relative change from the nominal damping over the nine levels (where both are defined and the",
              "nominal value is not 0):", "", "| metric | largest change |", "|---|---|"]
    for key, name, _ in KEYS:
        lines.append(f"| {name} | {100 * worst[key]:.0f} % |")
    open(out_md, "w").write("\n".join(lines) + "\n")
    print(out_md)


if __name__ == "__main__":
    main()
