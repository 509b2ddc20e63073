#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Torsional modes and modal damping ratios of a dctcal problem (docs/model.md, "Damping").

Model: one angle per body (bearings rigid), shafts k and c, gear meshes at their mean
stiffness along the line of action with base-circle lever arms and eq. (24) damping
c = 2 zeta_g sqrt(k m_eq), the vehicle mass as m r^2 on its body. A locked clutch joins its
two bodies; a slipping one adds nothing (its friction gradient is left out: that is the
self-excitation margin of docs/model.md, not damping). zeta_r = phi_r^T C phi_r / (2 w_r)
with mass-normalised phi_r. Pure Python (no numpy), like tools/engine_map.py.

usage: python3 tools/modal_damping.py [PROBLEM.yaml] [--scale X] [--derive]
  --scale X   multiply every damping coefficient by X (the damping_scale run option)
  --derive    the per-element procedure of docs/model.md: transmission shafts from zeta_T = 0.03
"""
import math
import re
import sys

ZETA_T = 0.03          # transmission-internal shaft modes (docs/model.md)
MODE_LIMIT_HZ = 500.0  # only modes below get a target
SHARE = 0.25           # a shaft belongs to the lowest mode holding >= 25 % of its strain energy
TRANSMISSION = ("odd_input", "even_input", "odd_transfer", "even_transfer")


# ---- a reader for the YAML subset of the problem files (flow maps in lists, block maps) ----
def _scalar(text):
    text = text.strip()
    if text.startswith("[") and text.endswith("]"):
        return [_scalar(x) for x in text[1:-1].split(",") if x.strip()]
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text.strip('"')


def _flow_map(text):
    body, out, depth, item = text.strip()[1:-1], {}, 0, ""
    for ch in body + ",":
        if ch == "," and depth == 0:
            if item.strip():
                key, _, value = item.partition(":")
                out[key.strip()] = _scalar(value)
            item = ""
            continue
        depth += ch == "["
        depth -= ch == "]"
        item += ch
    return out


def read_problem(path):
    lines = [re.sub(r"\s+#.*$", "", ln) if not ln.lstrip().startswith("#") else "" for ln in open(path)]
    sections, name, pending, block = {}, None, "", None
    for ln in lines:
        if not ln.strip():
            continue
        if not ln.startswith(" "):
            name = ln.split(":")[0]
            sections[name] = []
            block = None
            continue
        stripped = ln.strip()
        if pending or stripped.startswith("- {"):
            pending += " " + (stripped[2:] if stripped.startswith("- {") else stripped)
            if pending.count("{") == pending.count("}"):
                sections[name].append(_flow_map(pending.strip()))
                pending = ""
            continue
        if stripped.startswith("- ") and ":" in stripped:      # a block map in a list
            block = {}
            sections[name].append(block)
            stripped = stripped[2:]
        elif block is None:                                   # a block map section
            if not sections[name]:
                sections[name].append({})
            block = sections[name][0]
        key, _, value = stripped.partition(":")
        if value.strip():
            block[key.strip()] = _scalar(value)
    return sections


# ---- the model ----
def contact_ratio(z1, z2, m, alpha_deg):
    a = math.radians(alpha_deg)
    r1, r2 = z1 * m / 2, z2 * m / 2
    ra1, ra2, rb1, rb2 = r1 + m, r2 + m, r1 * math.cos(a), r2 * math.cos(a)
    path = math.sqrt(ra1 ** 2 - rb1 ** 2) + math.sqrt(ra2 ** 2 - rb2 ** 2) - (r1 + r2) * math.sin(a)
    return path / (math.pi * m * math.cos(a))


def build(problem, scale=1.0):
    """Bodies, inertias and the elements: (name, kind, stiffness, damping, b) with b the
    strain map {body: coefficient} (deflection = sum b_i theta_i)."""
    bodies = [b["name"] for b in problem["bodies"]]
    inertia = {b["name"]: b["inertia_kgm2"] for b in problem["bodies"]}
    veh = problem["vehicle"][0]
    inertia[veh["body"]] += veh["mass_kg"] * veh["wheel_radius_m"] ** 2
    elements = []
    for s in problem["shafts"]:
        elements.append((s["name"], "shaft", s["stiffness_nm_per_rad"], s.get("damping_nms_per_rad", 0.0) * scale,
                         {s["from"]: 1.0, s["to"]: -1.0}))
    for g in problem["meshes"]:
        m, a = g["normal_module_mm"] * 1e-3, math.radians(g["pressure_angle_deg"])
        ra, rb = 0.5 * g["driver_teeth"] * m * math.cos(a), 0.5 * g["driven_teeth"] * m * math.cos(a)
        eps = g.get("contact_ratio") or contact_ratio(g["driver_teeth"], g["driven_teeth"], g["normal_module_mm"],
                                                       g["pressure_angle_deg"])
        k1, k2 = g["single_pair_stiffness_n_per_m"], g["double_pair_stiffness_n_per_m"]
        k = k1 + (k2 - k1) * (eps - 1.0)
        ma, mb = inertia[g["driver"]] / ra ** 2, inertia[g["driven"]] / rb ** 2
        c = 2.0 * g.get("damping_ratio", 0.0) * math.sqrt(k * ma * mb / (ma + mb)) * scale
        elements.append((g["name"], "mesh", k, c, {g["driver"]: ra, g["driven"]: -rb}))
    return bodies, inertia, elements


def reduce(bodies, inertia, locked_pairs):
    """Generalised coordinates with each locked clutch's bodies joined: body -> coordinate."""
    coord = {b: i for i, b in enumerate(bodies)}
    for a, b in locked_pairs:
        ca, cb = coord[a], coord[b]
        for k in coord:
            if coord[k] == cb:
                coord[k] = ca
    names = sorted(set(coord.values()))
    index = {c: i for i, c in enumerate(names)}
    coord = {b: index[c] for b, c in coord.items()}
    mass = [0.0] * len(names)
    for b in bodies:
        mass[coord[b]] += inertia[b]
    return coord, mass


def matrices(coord, n, elements, which):
    mat = [[0.0] * n for _ in range(n)]
    for e in elements:
        value = e[2] if which == "k" else e[3]
        b = strain_vector(coord, n, e)
        for i in range(n):
            for j in range(n):
                mat[i][j] += value * b[i] * b[j]
    return mat


def strain_vector(coord, n, element):
    b = [0.0] * n
    for body, coef in element[4].items():
        b[coord[body]] += coef
    return b


def jacobi_eigen(a):
    """Eigenvalues and eigenvectors (columns) of a symmetric matrix, cyclic Jacobi."""
    n = len(a)
    a = [row[:] for row in a]
    v = [[float(i == j) for j in range(n)] for i in range(n)]
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(n) for j in range(n) if i != j)
        if off < 1e-30 * sum(a[i][i] ** 2 for i in range(n)):
            break
        for p in range(n):
            for q in range(p + 1, n):
                if abs(a[p][q]) < 1e-300:
                    continue
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp, akq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(n):
                    vkp, vkq = v[k][p], v[k][q]
                    v[k][p], v[k][q] = c * vkp - s * vkq, s * vkp + c * vkq
    return [a[i][i] for i in range(n)], v


def modes(problem, locked_pairs, scale=1.0, elements=None):
    bodies, inertia, elems = build(problem, scale)
    if elements is not None:
        elems = elements
    coord, mass = reduce(bodies, inertia, locked_pairs)
    n = len(mass)
    k = matrices(coord, n, elems, "k")
    a = [[k[i][j] / math.sqrt(mass[i] * mass[j]) for j in range(n)] for i in range(n)]
    lam, vec = jacobi_eigen(a)
    out = []
    for r in sorted(range(n), key=lambda i: lam[i]):
        if lam[r] <= 1e-12 * max(lam):
            continue  # the rigid rotation of the driveline
        w = math.sqrt(lam[r])
        phi = [vec[i][r] / math.sqrt(mass[i]) for i in range(n)]  # mass-normalised
        strain = {}
        damp = 0.0
        for e in elems:
            g = sum(bi * p for bi, p in zip(strain_vector(coord, n, e), phi)) ** 2
            strain[e[0]] = e[2] * g / (w * w)
            damp += e[3] * g
        kinetic = {b: inertia[b] * phi[coord[b]] ** 2 for b in bodies}
        out.append({"w": w, "hz": w / (2 * math.pi), "zeta": damp / (2 * w), "strain": strain,
                    "kinetic": kinetic, "phi": phi, "coord": coord})
    return out, elems


def configurations(problem):
    clutches = {c["name"]: (c["from"], c["to"]) for c in problem["clutches"]}
    shift = problem.get("shift", [{}])[0]
    off, on = shift.get("off_going_clutch", "odd"), shift.get("on_coming_clutch", "even")
    return [(off + " locked (old gear)", [clutches[off]]), (on + " locked (new gear)", [clutches[on]]),
            ("both slipping (inertia phase)", [])]


def report(problem, scale, elements=None):
    print(f"damping scale {scale:g}")
    print("| configuration | mode Hz | zeta | dominant strain energy | largest kinetic energy |")
    print("|---|---|---|---|---|")
    for label, locked in configurations(problem):
        ms, _ = modes(problem, locked, scale, elements)
        for m in ms:
            if m["hz"] > 20000:
                continue
            top = sorted(m["strain"].items(), key=lambda kv: -kv[1])[:2]
            body = max(m["kinetic"].items(), key=lambda kv: kv[1])
            print(f"| {label} | {m['hz']:.1f} | {m['zeta']:.4f} | "
                  + ", ".join(f"{k} {100 * v:.0f} %" for k, v in top) + f" | {body[0]} {100 * body[1]:.0f} % |")
    print()


def derive(problem):
    """docs/model.md: per-element damping of the transmission shafts from zeta_T on the modes
    they dominate (both clutches slipping), by the modal strain-energy method."""
    bodies, inertia, elems = build(problem)
    elems = [list(e) for e in elems]
    for _ in range(3):  # the couplings between modes are weak: a few sweeps settle it
        ms, _ = modes(problem, [], 1.0, [tuple(e) for e in elems])
        ms = [m for m in ms if m["hz"] < MODE_LIMIT_HZ]
        group = {}
        for e in elems:
            if e[1] != "shaft" or e[0] not in TRANSMISSION:
                continue
            for r, m in enumerate(ms):
                if m["strain"][e[0]] >= SHARE:
                    group.setdefault(r, []).append(e)
                    break
        for r, members in group.items():
            m = ms[r]
            coord, n = m["coord"], len(m["phi"])
            g = {e[0]: sum(bi * p for bi, p in zip(strain_vector(coord, n, e), m["phi"])) ** 2 for e in elems}
            others = sum(e[3] * g[e[0]] for e in elems if e not in members)
            beta = (2 * ZETA_T * m["w"] - others) / sum(e[2] * g[e[0]] for e in members)
            if beta <= 0.0:
                continue  # already damped enough: the reference value stays
            for e in members:
                e[3] = beta * e[2]
    print(f"per-element damping from zeta_T = {ZETA_T} (modes below {MODE_LIMIT_HZ:g} Hz, both slipping):")
    for e in elems:
        if e[1] == "shaft":
            print(f"  {e[0]}: {e[3]:.3g} N m s/rad")
    print()
    return [tuple(e) for e in elems]


def main(argv):
    path, scale, do_derive = "problems/sedan_dct6.yaml", 1.0, False
    args = iter(argv)
    for a in args:
        if a == "--scale":
            scale = float(next(args))
        elif a == "--derive":
            do_derive = True
        else:
            path = a
    problem = read_problem(path)
    print(f"# Torsional modes of {path} (bearings rigid, mean mesh stiffness)\n")
    if do_derive:
        elements = derive(problem)
        report(problem, 1.0, elements)
    else:
        report(problem, scale)


if __name__ == "__main__":
    main(sys.argv[1:])
