# Written by dctcal recalibrate from problems/sedan_dct6.yaml (docs/recalibrate.md).
# The vehicle's plant: the identified friction state, the diagnosed effect and the fitted plant factors,
# at the vehicle's throttle; the calibration axes are the nominal problem's.
name: sedan_dct6
description: C-segment sedan, wet 6-speed DCT, 1st->2nd upshift at 40 % throttle
bodies:
- {name: engine, inertia_kgm2: 0.149021}
- {name: drum, inertia_kgm2: 0.0449258}
- {name: odd_hub, inertia_kgm2: 0.0107822}
- {name: even_hub, inertia_kgm2: 0.00898517}
- {name: g1_pinion, inertia_kgm2: 4.49258e-05, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g1_wheel, inertia_kgm2: 0.00287525, mass_kg: 1.6, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g2_pinion, inertia_kgm2: 4.49258e-05, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g2_wheel, inertia_kgm2: 0.00143763, mass_kg: 1.1, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: fd1_pinion, inertia_kgm2: 0.0053911, mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: fd2_pinion, inertia_kgm2: 0.0053911, mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: diff_ring, inertia_kgm2: 0.053911, mass_kg: 8.0, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: wheels, inertia_kgm2: 4.0}
shafts:
- {name: damper, from: engine, to: drum, stiffness_nm_per_rad: 750, damping_nms_per_rad: 3}
- {name: odd_input, from: odd_hub, to: g1_pinion, stiffness_nm_per_rad: 13437.8, damping_nms_per_rad: 1}
- {name: even_input, from: even_hub, to: g2_pinion, stiffness_nm_per_rad: 143976, damping_nms_per_rad: 2}
- {name: odd_transfer, from: g1_wheel, to: fd1_pinion, stiffness_nm_per_rad: 47992.1, damping_nms_per_rad: 4.84}
- {name: even_transfer, from: g2_wheel, to: fd2_pinion, stiffness_nm_per_rad: 47992.1, damping_nms_per_rad: 4.84}
- {name: half_shafts, from: diff_ring, to: wheels, stiffness_nm_per_rad: 9598.43, damping_nms_per_rad: 40}
frictions:
- name: wet_lining
  law: exponential
  peak: 1.0
  mu_min: 0.02
  stages:
  - {name: early, life_start_km: 0, life_end_km: 100000, mu_s: 0.139998, k_per_mps: -0.0028407, mu_k: -0.189226}
  - {name: metaphase, life_start_km: 100000, life_end_km: 200000, mu_s: 0.124999, k_per_mps: -0.00355292,
    mu_k: -0.423708}
  - {name: final, life_start_km: 200000, life_end_km: 300000, mu_s: 0.109999, k_per_mps: -0.0042631, mu_k: -0.658191}
clutches:
- name: odd
  from: drum
  to: odd_hub
  friction: wet_lining
  actuation: pressure
  lining_outer_radius_m: 0.11
  lining_inner_radius_m: 0.09
  friction_faces: 6
  piston_outer_radius_m: 0.10
  piston_inner_radius_m: 0.08
  kiss_point_bar: 1.0
  max_line_pressure_bar: 10
  lock_tolerance_radps: 0.5
- name: even
  from: drum
  to: even_hub
  friction: wet_lining
  actuation: pressure
  lining_outer_radius_m: 0.078
  lining_inner_radius_m: 0.058
  friction_faces: 10
  piston_outer_radius_m: 0.075
  piston_inner_radius_m: 0.052
  kiss_point_bar: 1.0
  max_line_pressure_bar: 10
  lock_tolerance_radps: 0.5
meshes:
- {name: gear1, driver: g1_pinion, driven: g1_wheel, driver_teeth: 13, driven_teeth: 45, normal_module_mm: 2.25,
  pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
  damping_ratio: 0.07, backlash_um: 100, line_of_action_angle_deg: 20, te_amplitude_m: [5.0e-6, 1.5e-6],
  te_phase_rad: [0.0, 0.7]}
- {name: gear2, driver: g2_pinion, driven: g2_wheel, driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2.25,
  pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
  damping_ratio: 0.07, backlash_um: 100, line_of_action_angle_deg: 20, te_amplitude_m: [5.0e-6, 1.5e-6],
  te_phase_rad: [0.0, 0.7]}
- {name: fd1, driver: fd1_pinion, driven: diff_ring, driver_teeth: 17, driven_teeth: 70, normal_module_mm: 2.75,
  pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
  damping_ratio: 0.07, backlash_um: 125, line_of_action_angle_deg: 20, te_amplitude_m: [6.0e-6, 2.0e-6],
  te_phase_rad: [0.0, 1.1]}
- {name: fd2, driver: fd2_pinion, driven: diff_ring, driver_teeth: 17, driven_teeth: 70, normal_module_mm: 2.75,
  pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
  damping_ratio: 0.07, backlash_um: 125, line_of_action_angle_deg: 140, te_amplitude_m: [6.0e-6, 2.0e-6],
  te_phase_rad: [0.4, 1.5]}
engine:
  body: engine
  speed_axis_rpm: [750, 1000, 1250, 1500, 2000, 3000, 4200, 4500, 5000, 5500, 6200, 6500]
  map:
  - throttle: 0.0
    torque_nm: [-13.9502, -14.8802, -15.8102, -16.7402, -18.6002, -22.3203, -26.7843, -27.9004, -29.7604,
      -31.6204, -34.2244, -35.3405]
  - throttle: 0.1
    torque_nm: [5.48707, 10.5091, 16.9262, 21.9483, 20.3673, 17.2052, 13.4852, 11.8112, 7.3471, 2.88304,
      -2.69704, -6.04508]
  - throttle: 0.2
    torque_nm: [23.7153, 34.2244, 47.6166, 58.1258, 56.8237, 54.2197, 51.0577, 48.9186, 42.0365, 35.1545,
      26.8774, 21.3903]
  - throttle: 0.3
    torque_nm: [40.6415, 56.2657, 75.982, 91.6062, 90.5832, 88.5372, 85.9331, 83.3291, 74.215, 65.0078,
      54.2197, 46.7796]
  - throttle: 0.4
    torque_nm: [56.1727, 76.54, 102.115, 122.39, 121.646, 119.972, 118.019, 114.949, 103.696, 92.5362,
      79.423, 70.1229]
  - throttle: 0.5
    torque_nm: [70.2159, 94.7682, 125.645, 150.29, 149.639, 148.43, 146.942, 143.501, 130.388, 117.368,
      102.115, 91.1412]
  - throttle: 0.6
    torque_nm: [82.5851, 111.043, 146.57, 174.935, 174.563, 173.726, 172.61, 168.797, 154.103, 139.316,
      122.297, 109.834]
  - throttle: 0.8
    torque_nm: [102.022, 136.34, 179.213, 213.531, 213.345, 213.066, 212.787, 208.416, 191.024, 173.726,
      153.731, 139.037]
  - throttle: 1.0
    torque_nm: [111.601, 148.802, 195.303, 232.503, 232.503, 232.503, 232.503, 227.853, 209.253, 190.652,
      169.262, 153.452]
  torque_time_constant_s: 0.05
  intervention:
    enabled: false
    kp_nm_per_radps: 1.5
    ki_nm_per_rad: 15.0
    kd_nms2_per_rad: 0.0
    max_reduction_nm: 60.0
    sync_time_s: 0.30
  torque_reduction:
    enabled: true
    fraction: 0.299885
    delay_s: 0.009
    restore_time_s: 0.002
  reported_torque_factor: 0.930012
vehicle:
  body: wheels
  mass_kg: 1401.87
  wheel_radius_m: 0.305
  drag_coefficient: 0.259945
  frontal_area_m2: 2.2
  air_density_kg_m3: 1.206
  rolling_resistance_coefficient: 0.0103978
  road_grade_rad: 0.0
  speed_reading_gain: 1.00032
shift:
  from_gear: "1"
  to_gear: "2"
  off_going_clutch: odd
  on_coming_clutch: even
  schedule_throttle: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
  schedule_speed_kmh: [10, 15, 20, 26, 32, 38]
  throttle: 0.4
  holding_pressure_bar: 2.54914
  off_going_step_margin: 1.3
  off_going_release_rate_bar_per_s: 19.9999
  fill_pressure_bar: 4
  fill_time_s: 0.08
  rise_rate_bar_per_s: {min: 5, max: 40, nominal: 20, levels: [10, 20, 35]}
  max_pressure_bar: {min: 3.0, max: 8.0, nominal: 5.5, levels: [4.0, 5.5, 7.0]}
  settle_time_s: 0.30
  post_shift_time_s: 0.30
  max_shift_time_s: 2.0
  control: paper
  off_going_step: false
  off_going_release_delay_s: 0
  fill_pulse_time_s: 0.06
initial:
  mode: from_schedule
solver:
  integrator_full: erk
  integrator_fast: bdf
  rtol: 1.0e-5
  atol_angle_rad: 1.0e-8
  atol_speed_radps: 1.0e-6
  atol_displacement_m: 1.0e-10
  output_interval_s: 2.0e-4
  max_steps: 500000
  max_order: 4
  full_tolerance_factor: 20
  lock_stabilisation_s: 1.0e-3
  damping_scale: 0.949921
metrics:
  stick_slip_hysteresis_radps: 1.0
  sensor_sample_hz: 500
  sensor_cutoff_hz: 150
  engagements_per_km: 4.805
calibration:
  weights:
    hub_speed_std: 0.4
    stick_slip: 0.2
    friction_loss: 0.2
    shift_time: 0.2
  reference:
    hub_speed_std_rpm: 150
    stick_slip_count: 5
    friction_loss_J: 3000
    shift_time_s: 0.4
  limits:
    max_friction_loss_J: 6000
    max_shift_time_s: 0.8
  dense_grid: [25, 25]
  life_points_km: [0, 25000, 50000, 75000, 100000, 125000, 150000, 175000, 200000, 225000, 250000, 275000,
    300000]
  method: nlopt
  fidelity: full
  max_evaluations: 60
  time_limit_s: 900
  seed: 20201
  stick_slip_soft_scale_radps: 1.0
  failure_penalty: 100
  table_prefix: DCT_K2
  label_map: "/work/main/problems/sedan_dct6.labels.yaml"
  torque_levels:
  - {input_torque_Nm: 60, reference: {friction_loss_J: 1000}, limits: {max_friction_loss_J: 2000}}
  - {input_torque_Nm: 130, reference: {friction_loss_J: 3000}, limits: {max_friction_loss_J: 6000}}
  - {input_torque_Nm: 230, reference: {friction_loss_J: 8500}, limits: {max_friction_loss_J: 17000}}
  torque_reserve_factor: 1.2
  smoothing_weight: 0.02
