# SPDX-License-Identifier: MIT
# Modelica.Mechanics.Rotational.Examples.CoupledClutches, as specified in
# ../shared/validation/coupled-clutches/README.md: four unit inertias, three friction
# clutches with force actuation, a 5 Hz drive torque on J1. No springs, no engine, no
# vehicle, no shift controller. tests/test_coupled_clutches.c compares with MapleSim.
name: coupled_clutches
description: MSL CoupledClutches benchmark (4 inertias, 3 coupled clutches)

bodies:
  - {name: J1, inertia_kgm2: 1.0, initial_speed_radps: 10.0}
  - {name: J2, inertia_kgm2: 1.0, initial_speed_radps: 0.0}
  - {name: J3, inertia_kgm2: 1.0, initial_speed_radps: 0.0}
  - {name: J4, inertia_kgm2: 1.0, initial_speed_radps: 0.0}

frictions:
  - name: msl_default
    law: constant
    peak: 1.1              # static limit = 1.1 x sliding torque at zero slip
    stages:
      - {name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.5}

clutches:
  - name: clutch1
    from: J1
    to: J2
    friction: msl_default
    actuation: force
    torque_arm_m: 1.0      # cgeo
    max_normal_force_n: 20
    force_signal: {kind: sine, amplitude: 1.0, frequency_hz: 0.2, phase_rad: 1.57}
    lock_tolerance_radps: 1.0e-3
  - name: clutch2
    from: J2
    to: J3
    friction: msl_default
    actuation: force
    torque_arm_m: 1.0
    max_normal_force_n: 20
    force_signal: {kind: step, amplitude: 1.0, start_time_s: 0.4}
    lock_tolerance_radps: 1.0e-3
  - name: clutch3
    from: J3
    to: J4
    friction: msl_default
    actuation: force
    torque_arm_m: 1.0
    max_normal_force_n: 20
    force_signal: {kind: step, amplitude: 1.0, start_time_s: 0.9}
    lock_tolerance_radps: 1.0e-3

torque_sources:
  - name: drive
    body: J1
    signal: {kind: sine, amplitude: 10.0, frequency_hz: 5.0, phase_rad: 0.0}

initial:
  mode: explicit

solver:
  integrator_full: bdf
  integrator_fast: bdf
  rtol: 1.0e-10
  atol_angle_rad: 1.0e-10
  atol_speed_radps: 1.0e-10
  output_interval_s: 1.0e-4
  end_time_s: 1.5
  max_steps: 100000
  lock_stabilisation_s: 1.0e-3
