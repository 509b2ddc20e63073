# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: more meshes than the documented 64 (issue 9 #11)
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
meshes:
  - {name: m0, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m1, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m2, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m3, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m4, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m5, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m6, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m7, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m8, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m9, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m10, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m11, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m12, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m13, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m14, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m15, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m16, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m17, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m18, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m19, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m20, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m21, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m22, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m23, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m24, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m25, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m26, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m27, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m28, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m29, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m30, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m31, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m32, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m33, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m34, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m35, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m36, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m37, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m38, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m39, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m40, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m41, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m42, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m43, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m44, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m45, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m46, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m47, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m48, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m49, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m50, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m51, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m52, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m53, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m54, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m55, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m56, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m57, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m58, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m59, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m60, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m61, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m62, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m63, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
  - {name: m64, driver: J1, driven: J2, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2, pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2e8, double_pair_stiffness_n_per_m: 3e8}
