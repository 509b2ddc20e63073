# SPDX-License-Identifier: MIT
# Closed-form case (tests/test_clutch_closed_form.c): J1 spun up at 150 rad/s with a
# constant 23.7 N m drive; J2 at rest; a constant-mu clutch with a constant clamp force
# (sliding torque 61.3 N m) engages at t = 0 and locks when the speeds meet.
name: single_clutch
description: one clutch engagement with constant mu and constant torque
bodies:
  - {name: J1, inertia_kgm2: 0.385, initial_speed_radps: 150.0}
  - {name: J2, inertia_kgm2: 0.917, initial_speed_radps: 0.0}
frictions:
  - name: constant
    law: constant
    peak: 1.0
    stages:
      - {name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.613}
clutches:
  - name: c
    from: J1
    to: J2
    friction: constant
    actuation: force
    torque_arm_m: 0.1
    max_normal_force_n: 1000
    force_signal: {kind: constant, offset: 1.0}
    lock_tolerance_radps: 1.0e-3
torque_sources:
  - {name: drive, body: J1, signal: {kind: constant, offset: 23.7}}
initial:
  mode: explicit
solver:
  integrator_full: bdf
  integrator_fast: bdf
  rtol: 1.0e-10
  atol_angle_rad: 1.0e-10
  atol_speed_radps: 1.0e-10
  output_interval_s: 1.0e-3
  end_time_s: 1.5
