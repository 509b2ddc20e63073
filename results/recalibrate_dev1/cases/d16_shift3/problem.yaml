# Written by dctcal recalibrate from problems/sedan_dct6.yaml (docs/recalibrate.md).
# The vehicle's plant: the identified friction state, the diagnosed effect and the fitted plant factors,
# at the vehicle's throttle; the calibration axes are the nominal problem's.
name: sedan_dct6
description: C-segment sedan, wet 6-speed DCT, 1st->2nd upshift at 40 % throttle
bodies:
- {name: engine, inertia_kgm2: 0.147282}
- {name: drum, inertia_kgm2: 0.0504962}
- {name: odd_hub, inertia_kgm2: 0.0121191}
- {name: even_hub, inertia_kgm2: 0.0100992}
- {name: g1_pinion, inertia_kgm2: 5.04962e-05, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g1_wheel, inertia_kgm2: 0.00323176, mass_kg: 1.6, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g2_pinion, inertia_kgm2: 5.04962e-05, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: g2_wheel, inertia_kgm2: 0.00161588, mass_kg: 1.1, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: fd1_pinion, inertia_kgm2: 0.00605954, mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: fd2_pinion, inertia_kgm2: 0.00605954, mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: diff_ring, inertia_kgm2: 0.0605954, mass_kg: 8.0, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
- {name: wheels, inertia_kgm2: 4.0}
shafts:
- {name: damper, from: engine, to: drum, stiffness_nm_per_rad: 480, damping_nms_per_rad: 3}
- {name: odd_input, from: odd_hub, to: g1_pinion, stiffness_nm_per_rad: 14620.1, damping_nms_per_rad: 1}
- {name: even_input, from: even_hub, to: g2_pinion, stiffness_nm_per_rad: 156644, damping_nms_per_rad: 2}
- {name: odd_transfer, from: g1_wheel, to: fd1_pinion, stiffness_nm_per_rad: 52214.7, damping_nms_per_rad: 4.84}
- {name: even_transfer, from: g2_wheel, to: fd2_pinion, stiffness_nm_per_rad: 52214.7, damping_nms_per_rad: 4.84}
- {name: half_shafts, from: diff_ring, to: wheels, stiffness_nm_per_rad: 10442.9, damping_nms_per_rad: 40}
frictions:
- name: wet_lining
  law: exponential
  peak: 1.0
  mu_min: 0.02
  stages:
  - {name: early, life_start_km: 0, life_end_km: 100000, mu_s: 0.140004, k_per_mps: -0.00625876, mu_k: 0.0666676}
  - {name: metaphase, life_start_km: 100000, life_end_km: 200000, mu_s: 0.125003, k_per_mps: -0.00782797,
    mu_k: 0.00277658}
  - {name: final, life_start_km: 200000, life_end_km: 300000, mu_s: 0.110003, k_per_mps: -0.00939266,
    mu_k: -0.0611144}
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
    torque_nm: [-15.0801, -16.0855, -17.0908, -18.0961, -20.1068, -24.1282, -28.9538, -30.1602, -32.1709,
      -34.1816, -36.9966, -38.203]
  - throttle: 0.1
    torque_nm: [5.93151, 11.3604, 18.2972, 23.726, 22.017, 18.5988, 14.5774, 12.7678, 7.94219, 3.11656,
      -2.91549, -6.53472]
  - throttle: 0.2
    torque_nm: [25.6362, 36.9966, 51.4735, 62.8338, 61.4263, 58.6114, 55.1932, 52.8809, 45.4414, 38.0019,
      29.0544, 23.1228]
  - throttle: 0.3
    torque_nm: [43.9334, 60.8231, 82.1364, 99.0261, 97.9202, 95.7085, 92.8935, 90.0786, 80.2262, 70.2733,
      58.6114, 50.5687]
  - throttle: 0.4
    torque_nm: [60.7226, 82.7396, 110.386, 132.303, 131.499, 129.689, 127.578, 124.26, 112.096, 100.031,
      85.8561, 75.8027]
  - throttle: 0.5
    torque_nm: [75.9033, 102.444, 135.822, 162.463, 161.759, 160.452, 158.844, 155.124, 140.949, 126.874,
      110.386, 98.5234]
  - throttle: 0.6
    torque_nm: [89.2743, 120.038, 158.442, 189.105, 188.703, 187.798, 186.591, 182.469, 166.585, 150.6,
      132.202, 118.731]
  - throttle: 0.8
    torque_nm: [110.286, 147.383, 193.729, 230.826, 230.625, 230.324, 230.022, 225.297, 206.497, 187.798,
      166.183, 150.298]
  - throttle: 1.0
    torque_nm: [120.641, 160.855, 211.122, 251.335, 251.335, 251.335, 251.335, 246.309, 226.202, 206.095,
      182.972, 165.881]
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
    fraction: 0.299967
    delay_s: 0.009
    restore_time_s: 0.011
  reported_torque_factor: 1.00534
vehicle:
  body: wheels
  mass_kg: 1475.3
  wheel_radius_m: 0.305
  drag_coefficient: 0.45
  frontal_area_m2: 2.2
  air_density_kg_m3: 1.206
  rolling_resistance_coefficient: 0.018
  road_grade_rad: 0.0
  speed_reading_gain: 0.99945
shift:
  from_gear: "1"
  to_gear: "2"
  off_going_clutch: odd
  on_coming_clutch: even
  schedule_throttle: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
  schedule_speed_kmh: [10, 15, 20, 26, 32, 38]
  throttle: 0.4
  holding_pressure_bar: 2.76039
  off_going_step_margin: 1.3
  off_going_release_rate_bar_per_s: 20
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
  damping_scale: 0.86278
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
