# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: a step budget of 10^12 per output interval (issue 9 #6)
name: bad_example
bodies:
  - {name: J1, inertia_kgm2: 0.385, initial_speed_radps: 150.0}
  - {name: J2, inertia_kgm2: 0.917}
frictions:
  - name: dry
    law: constant
    stages: [{name: nominal, life_start_km: 0, life_end_km: 1, mu_s: 0.6}]
clutches:
  - {name: c, from: J1, to: J2, friction: dry, actuation: force, torque_arm_m: 0.1, max_normal_force_n: 1000,
     force_signal: {kind: constant, offset: 1.0}}
torque_sources:
  - {name: drive, body: J1, signal: {kind: constant, offset: 23.7}}
solver:
  max_steps: 1000000000000
