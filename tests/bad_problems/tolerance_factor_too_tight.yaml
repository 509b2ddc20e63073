# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: full fidelity relative tolerance 1e-12 x 0.01 = 1e-14
name: bad_example
bodies:
  - {name: engine,   inertia_kgm2: 0.16}
  - {name: drum,     inertia_kgm2: 0.05}
  - {name: odd_hub,  inertia_kgm2: 0.012}
  - {name: even_hub, inertia_kgm2: 0.010}
  - {name: wheels,   inertia_kgm2: 4.0}
shafts:
  - {name: damper, from: engine,  to: drum,   stiffness_nm_per_rad: 600, damping_nms_per_rad: 3}
  - {name: output, from: odd_hub, to: wheels, stiffness_nm_per_rad: 10000}
frictions:
  - name: wet
    law: linear
    stages:
      - {name: early, life_start_km: 0, life_end_km: 100000, mu_s: 0.14, k_per_mps: -0.002}
clutches:
  - name: odd
    from: drum
    to: odd_hub
    friction: wet
    actuation: pressure
    lining_outer_radius_m: 0.11
    lining_inner_radius_m: 0.09
    friction_faces: 6
    piston_outer_radius_m: 0.10
    piston_inner_radius_m: 0.08
    kiss_point_bar: 1.0
    max_line_pressure_bar: 10
  - name: even
    from: drum
    to: even_hub
    friction: wet
    actuation: pressure
    lining_outer_radius_m: 0.078
    lining_inner_radius_m: 0.058
    friction_faces: 10
    piston_outer_radius_m: 0.075
    piston_inner_radius_m: 0.052
    kiss_point_bar: 1.0
meshes:
  - {name: gear2, driver: even_hub, driven: wheels, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2.25,
     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
     te_amplitude_m: [5.0e-6, 1.5e-6], te_phase_rad: [0.0, 0.7]}
engine:
  body: engine
  speed_axis_rpm: [1000, 2000, 4000, 6000]
  map:
    - {throttle: 0.0, torque_nm: [-16, -20, -26, -36]}
    - {throttle: 0.5, torque_nm: [100, 160, 158, 110]}
    - {throttle: 1.0, torque_nm: [160, 250, 250, 182]}
  intervention: {kp_nm_per_radps: 1.5, ki_nm_per_rad: 15, max_reduction_nm: 60, sync_time_s: 0.3}
vehicle:
  body: wheels
  mass_kg: 1500
  wheel_radius_m: 0.305
  drag_coefficient: 0.30
  frontal_area_m2: 2.2
  rolling_resistance_coefficient: 0.012
shift:
  from_gear: "1"
  to_gear: "2"
  off_going_clutch: odd
  on_coming_clutch: even
  schedule_throttle:  [0.0, 0.4, 1.0]
  schedule_speed_kmh: [10,  20,  38]
  throttle: 0.4
  holding_pressure_bar: 8.0
  off_going_release_rate_bar_per_s: 20
  fill_pressure_bar: 4.0
  fill_time_s: 0.08
  rise_rate_bar_per_s: {min: 5,   max: 40,  nominal: 20,  levels: [10, 20, 35]}
  max_pressure_bar:    {min: 3.0, max: 8.0, nominal: 5.5, levels: [4.0, 5.5, 7.0]}
solver: {rtol: 1.0e-12, full_tolerance_factor: 0.01}
initial:
  mode: from_schedule
