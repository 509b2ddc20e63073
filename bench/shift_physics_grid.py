#!/usr/bin/env python3
"""The issue-11 "done when" checks on the paper's 3x3 levels x 3 stages, from each run's
trace.csv, events.csv and metrics.json, in one control mode. Writes a Markdown report.

usage: bench/shift_physics_grid.py BIN PROBLEM MODE OUT.md [--friction-law L] [--effect SPEC]...
  BIN      the dctcal binary (build/dctcal)
  PROBLEM  problems/sedan_dct6.yaml
  MODE     coordinated | paper (passed as --shift-control)
Runs 27 simulations at full fidelity (about 30 s on the 2-core machine)."""
import csv, json, math, os, subprocess, sys, tempfile

STAGES = ["early", "metaphase", "final"]
RATES = [10, 20, 35]
PRESSURES = [4.0, 5.5, 7.0]


def run(binary, problem, mode, law, effects, stage, rate, p, out):
    cmd = [binary, "simulate", problem, "--stage", stage, "--rise-rate", str(rate), "--max-pressure", str(p),
           "--shift-control", mode, "--out", out, "--no-plot", "--quiet"]
    if law:
        cmd += ["--friction-law", law]
    for e in effects:
        cmd += ["--effect", e]
    subprocess.run(cmd, check=True)
    m = json.load(open(os.path.join(out, "metrics.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "trace.csv"))))
    col = lambda n: [float(x[n]) for x in rows]
    t = col("time_s")
    slip = [-x for x in col("even_slip_rpm")]  # drive sense: drum faster than the even hub
    ts = m["t_sync_s"]
    r = dict(stage=stage, rate=rate, p=p, sync=m["synchronised"], reason=m["sync_reason"],
             T=m["shift_time_s"], fl=m["friction_loss_J"], ss=m["stick_slip_count"],
             raw=m["raw_lock_to_slip"], std=m["hub_speed_std_rpm"], se=m["self_excitation_rpm"],
             sh=m["shuffle_rpm"], share=m["handover_share_min"], mesh=m["mesh_dynamic_factor_max"],
             hub=m["min_hub_speed_rpm"], rev=m["slip_reversal"], local=m["mesh_local_factor_max"],
             sep=sum(v for v in (m["mesh_separations"] or {}).values() if v is not None),
             dip=m["hub_speed_dip_rpm"])
    # Done-when 1: |slip| <= band for the dwell after t_sync (the trace, not the run's own flag).
    r["dwell_ok"] = None
    r["dwell_locks"] = r["dwell_mean"] = None
    if ts is not None:
        band, dwell = m["sync_band_rpm"], m["sync_dwell_s"]
        idx = [i for i in range(len(t)) if ts <= t[i] <= ts + dwell]
        r["dwell_ok"] = all(0.0 - 1e-6 <= slip[i] <= band + 1e-6 for i in idx)
        r["dwell_mean"] = sum(slip[i] for i in idx) / len(idx)
        n = 0
        for e in csv.DictReader(open(os.path.join(out, "events.csv"))):
            if e["element"] == "even" and ts <= float(e["time_s"]) <= ts + dwell and e["to"] == "locked":
                n += 1
        r["dwell_locks"] = n
    # The on-coming pressure the ramp had reached when the slip loop took over (coordinated),
    # or its peak before sync (paper): where it is under p_max, p_max cannot act.
    phase, pe = col("shift_phase"), col("even_pressure_bar")
    eng = [i for i in range(len(t)) if phase[i] == 5]
    end = eng[0] if eng else next((i for i in range(len(t)) if ts is not None and t[i] >= ts), len(t) - 1)
    r["p_reached"] = max(pe[: end + 1])
    return r


def fmt(x, d=1):
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    return f"{x:.{d}f}"


def main():
    if len(sys.argv) < 5 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2)
    binary, problem, mode, out_md = sys.argv[1:5]
    law, effects, rest = None, [], sys.argv[5:]
    while rest:
        if rest[0] == "--friction-law" and len(rest) > 1:
            law, rest = rest[1], rest[2:]
        elif rest[0] == "--effect" and len(rest) > 1:
            effects, rest = effects + [rest[1]], rest[2:]
        else:
            sys.exit(f"shift_physics_grid.py: unknown argument '{rest[0]}'")
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for st in STAGES:
            for rate in RATES:
                for p in PRESSURES:
                    runs.append(run(binary, problem, mode, law, effects, st, rate, p, os.path.join(tmp, f"{st}_{rate}_{p}")))
    synced = [r for r in runs if r["sync"]]
    mono = True
    for st in STAGES:
        for p in PRESSURES:
            T = [next(r["T"] for r in runs if r["stage"] == st and r["rate"] == q and r["p"] == p) for q in RATES]
            if any(x is None for x in T) or not all(T[i + 1] < T[i] for i in range(2)):
                mono = False
    extra = (f" --friction-law {law}" if law else "") + "".join(f" --effect {e}" for e in effects)
    lines = [f"# Shift physics on the paper's levels: `{mode}` mode" + (f", `{law}` friction law" if law else "")
             + "".join(f", effect `{e}`" for e in effects), "",
             f"Made by `bench/shift_physics_grid.py build/dctcal {problem} {mode} {out_md}{extra}`: 27 full-fidelity runs, read from each run's",
             "trace.csv, events.csv and metrics.json.", "",
             "## The issue's checks", "",
             "| check | result |", "|---|---|",
             f"| runs synchronised | {len(synced)} of 27 (the others say why below) |",
             f"| synchronised runs whose slip stays in [0, 50] rpm for 0.2 s after t_sync (trace) | "
             f"{sum(1 for r in synced if r['dwell_ok'])} of {len(synced)} |",
             f"| least handover share (clutches' share of the pre-shift clutch share, off-going 95→5 %) | "
             f"{fmt(min((r['share'] for r in runs if r['share'] is not None), default=None), 3)} (≥ 0.9 asked) |",
             f"| largest mesh peak / peak of its 50 ms average | "
             f"{fmt(max((r['mesh'] for r in runs if r['mesh'] is not None), default=None), 2)} (≤ 2 asked) |",
             f"| largest local mesh factor (peak over the local 50 ms average where the mesh is loaded) | "
             f"{fmt(max((r['local'] for r in runs if r['local'] is not None), default=None), 2)} |",
             f"| tooth separations of a loaded mesh (force leaves its drive flank), all runs | "
             f"{sum(r['sep'] for r in runs)} |",
             f"| largest hub speed dip below its 50 ms average | "
             f"{fmt(max((r['dip'] for r in runs if r['dip'] is not None), default=None), 0)} rpm |",
             f"| lowest hub speed | {fmt(min((r['hub'] for r in runs if r['hub'] is not None), default=None), 0)} rpm (≥ 0 asked) |",
             f"| runs with an on-coming slip reversal after the off-going opened | "
             f"{sum(1 for r in runs if r['rev'])} |",
             f"| shift time falls with the rise rate at every stage and pressure | {'yes' if mono else '**no**'} |",
             f"| synchronised runs with a lock in the dwell (stick, not micro-slip) | "
             f"{sum(1 for r in synced if r['dwell_locks'])} |", "",
             "## Every run", "",
             "p reached: the on-coming pressure when the slip loop took over (coordinated) or its peak before",
             "sync (paper); a maximum pressure above it cannot act. Dwell: mean slip and locks in the 0.2 s",
             "after t_sync. std: eq. (51); self-exc.: above 25 Hz in the last part of the slip; shuffle: after",
             "sync (docs/metrics.md).", "",
             "| stage | bar/s | p_max bar | sync | time s | loss J | stick-slips (raw) | std rpm | self-exc. rpm "
             "| shuffle rpm | handover | mesh | p reached bar | dwell slip rpm | dwell locks |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['stage']} | {r['rate']} | {r['p']} | {fmt(r['sync'])} | {fmt(r['T'], 3)} | {fmt(r['fl'], 0)} "
                     f"| {r['ss'] if r['ss'] is not None else '—'} ({r['raw']}) | {fmt(r['std'])} | {fmt(r['se'])} "
                     f"| {fmt(r['sh'])} | {fmt(r['share'], 3)} | {fmt(r['mesh'], 2)} | {fmt(r['p_reached'], 2)} "
                     f"| {fmt(r['dwell_mean'])} | {r['dwell_locks'] if r['dwell_locks'] is not None else '—'} |")
    for r in runs:
        if not r["sync"]:
            lines.append(f"\n{r['stage']} {r['rate']} bar/s {r['p']} bar: {r['reason']}")
    open(out_md, "w").write("\n".join(lines) + "\n")
    print(f"{out_md}: {len(synced)}/27 synchronised")


if __name__ == "__main__":
    main()
