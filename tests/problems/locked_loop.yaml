# SPDX-License-Identifier: MIT
# Three clutches locked in a ring (tests/test_tie_up.c): the lock constraints are
# linearly dependent, which dctcal must report, not hide.
name: locked_loop
description: a loop of locked clutches
bodies:
  - {name: b0, inertia_kgm2: 0.2, initial_speed_radps: 10.0}
  - {name: b1, inertia_kgm2: 0.3, initial_speed_radps: 10.0}
  - {name: b2, inertia_kgm2: 0.4, initial_speed_radps: 10.0}
frictions:
  - name: constant
    law: constant
    stages:
      - {name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.5}
clutches:
  - {name: c01, from: b0, to: b1, friction: constant, actuation: force, torque_arm_m: 0.1,
     max_normal_force_n: 1000, force_signal: {kind: constant, offset: 1.0}}
  - {name: c12, from: b1, to: b2, friction: constant, actuation: force, torque_arm_m: 0.1,
     max_normal_force_n: 1000, force_signal: {kind: constant, offset: 1.0}}
  - {name: c20, from: b2, to: b0, friction: constant, actuation: force, torque_arm_m: 0.1,
     max_normal_force_n: 1000, force_signal: {kind: constant, offset: 1.0}}
torque_sources:
  - {name: drive, body: b0, signal: {kind: constant, offset: 5.0}}
initial:
  mode: explicit
