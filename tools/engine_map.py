#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Prints the engine map block of problems/sedan_dct6.yaml from the part-load law in
../shared/reference/sedan-dct6.json: T = T_drag + (T_full - T_drag) * (1 - (1 - thr)^1.6),
T_drag = -(12 + 0.004 n). Run: python3 tools/engine_map.py"""
full = {750: 120, 1000: 160, 1250: 210, 1500: 250, 2000: 250, 3000: 250, 4200: 250,
        4500: 245, 5000: 225, 5500: 205, 6200: 182, 6500: 165}
speeds = sorted(full)
print("  speed_axis_rpm: [" + ", ".join(str(s) for s in speeds) + "]")
print("  map:")
for thr in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0):
    row = []
    for n in speeds:
        drag = -(12 + 0.004 * n)
        row.append(drag + (full[n] - drag) * (1 - (1 - thr) ** 1.6))
    print(f"    - throttle: {thr:.1f}")
    print("      torque_nm: [" + ", ".join(f"{v:.1f}" for v in row) + "]")
