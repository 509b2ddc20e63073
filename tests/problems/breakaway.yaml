# SPDX-License-Identifier: MIT
# Break-away case (tests/test_clutch_closed_form.c): J1 and J2 locked at 40 rad/s; the
# drive torque on J1 grows as 80 sin(2 pi 0.5 t) N m. The lock torque is
# T_lock = T J2/(J1+J2); the clutch (T_hold = peak * mu * F * arm = 1.2*0.4*500*0.1 = 24 N m)
# breaks away when T_lock first exceeds 24 N m.
name: breakaway
description: a locked clutch breaking away under a growing torque
bodies:
  - {name: J1, inertia_kgm2: 0.3, initial_speed_radps: 40.0}
  - {name: J2, inertia_kgm2: 0.7, initial_speed_radps: 40.0}
frictions:
  - name: constant
    law: constant
    peak: 1.2
    stages:
      - {name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.4}
clutches:
  - name: c
    from: J1
    to: J2
    friction: constant
    actuation: force
    torque_arm_m: 0.1
    max_normal_force_n: 500
    force_signal: {kind: constant, offset: 1.0}
    lock_tolerance_radps: 1.0e-3
torque_sources:
  - {name: drive, body: J1, signal: {kind: sine, amplitude: 80.0, frequency_hz: 0.5, phase_rad: 0.0}}
initial:
  mode: explicit
solver:
  integrator_full: bdf
  integrator_fast: bdf
  rtol: 1.0e-10
  atol_angle_rad: 1.0e-10
  atol_speed_radps: 1.0e-10
  output_interval_s: 1.0e-3
  end_time_s: 0.6
