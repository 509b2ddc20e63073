# SPDX-License-Identifier: MIT
# Tie-up (tests/test_tie_up.c): one drum, two hubs, both clutches locked at once, the
# hubs joined by a shaft so the locked path closes a loop through an elastic element.
name: tie_up
description: both clutches locked at once
bodies:
  - {name: drum, inertia_kgm2: 0.2,  initial_speed_radps: 50.0}
  - {name: hub1, inertia_kgm2: 0.05, initial_speed_radps: 50.0}
  - {name: hub2, inertia_kgm2: 0.08, initial_speed_radps: 50.0}
shafts:
  - {name: link, from: hub1, to: hub2, stiffness_nm_per_rad: 2000, damping_nms_per_rad: 0.5}
frictions:
  - name: constant
    law: constant
    stages:
      - {name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.5}
clutches:
  - {name: a, from: drum, to: hub1, friction: constant, actuation: force, torque_arm_m: 0.1,
     max_normal_force_n: 1000, force_signal: {kind: constant, offset: 1.0}}
  - {name: b, from: drum, to: hub2, friction: constant, actuation: force, torque_arm_m: 0.1,
     max_normal_force_n: 1000, force_signal: {kind: constant, offset: 1.0}}
torque_sources:
  - {name: drive, body: drum, signal: {kind: constant, offset: 30.0}}
initial:
  mode: explicit
solver:
  integrator_full: bdf
  integrator_fast: bdf
  rtol: 1.0e-9
  atol_angle_rad: 1.0e-10
  atol_speed_radps: 1.0e-10
  output_interval_s: 1.0e-3
  end_time_s: 0.5
