# Bad problem file for tests/test_problem.c: an off-going step margin so large the run never ends (1e8 ran for hours)
# SPDX-License-Identifier: MIT
# Default problem: 1st -> 2nd power-on upshift of a C-segment FWD sedan with a wet
# 6-speed DCT (DQ250 class). Values from ../shared/reference/sedan-dct6.json unless a
# comment says otherwise; [est] marks an engineering estimate made for dctcal.
# Every key and unit: docs/problem-format.md.
name: sedan_dct6
description: C-segment sedan, wet 6-speed DCT, 1st->2nd upshift at 40 % throttle

bodies:
  - {name: engine,     inertia_kgm2: 0.16}
  - {name: drum,       inertia_kgm2: 0.05}
  - {name: odd_hub,    inertia_kgm2: 0.012}
  - {name: even_hub,   inertia_kgm2: 0.010}
  # gears; mass_kg > 0 gives the bearing x/y DOFs at full fidelity
  - {name: g1_pinion,  inertia_kgm2: 5.0e-5, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  - {name: g1_wheel,   inertia_kgm2: 0.0032, mass_kg: 1.6, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  - {name: g2_pinion,  inertia_kgm2: 5.0e-5, mass_kg: 0.3, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  - {name: g2_wheel,   inertia_kgm2: 0.0016, mass_kg: 1.1, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  # final-drive pinion with its transfer shaft lumped (reference output_shaft_inertia); mass [est]
  - {name: fd1_pinion, inertia_kgm2: 0.006,  mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  - {name: fd2_pinion, inertia_kgm2: 0.006,  mass_kg: 1.5, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  # differential and crown wheel; mass [est]
  - {name: diff_ring,  inertia_kgm2: 0.06,   mass_kg: 8.0, bearing_stiffness_n_per_m: 5.0e8, bearing_damping_ns_per_m: 1000}
  # four road wheels (1.0 each); the vehicle mass is added as m*r^2 by the vehicle load
  - {name: wheels,     inertia_kgm2: 4.0}

shafts:
  - {name: damper,        from: engine,     to: drum,       stiffness_nm_per_rad: 600,    damping_nms_per_rad: 3}
  - {name: odd_input,     from: odd_hub,    to: g1_pinion,  stiffness_nm_per_rad: 14000,  damping_nms_per_rad: 1}
  - {name: even_input,    from: even_hub,   to: g2_pinion,  stiffness_nm_per_rad: 150000, damping_nms_per_rad: 2}
  # transfer shafts between the speed gear and the final-drive pinion [est: d30 L150 mm steel];
  # damping [est: modal zeta_T = 0.03 on the hub/transfer mode (109 Hz, both clutches slipping),
  # per element by the modal strain-energy method: python3 tools/modal_damping.py --derive,
  # docs/model.md "Damping"] (was 1 N m s/rad, a guess: zeta 0.013 on that mode)
  - {name: odd_transfer,  from: g1_wheel,   to: fd1_pinion, stiffness_nm_per_rad: 50000,  damping_nms_per_rad: 4.84}
  - {name: even_transfer, from: g2_wheel,   to: fd2_pinion, stiffness_nm_per_rad: 50000,  damping_nms_per_rad: 4.84}
  # two half shafts in parallel (5000 N m/rad and 20 N m s/rad each)
  - {name: half_shafts,   from: diff_ring,  to: wheels,     stiffness_nm_per_rad: 10000,  damping_nms_per_rad: 40}

frictions:
  - name: wet_lining
    # eq. (10), the default: bounded below by mu_k, its gradient fading at high slip. "linear"
    # selects eq. (11), its Taylor expansion at zero slip (same k; --friction-law linear).
    law: exponential
    peak: 1.0              # break-away = sliding torque at zero slip (mu(0) = mu_s)
    mu_min: 0.02           # a guard only: mu stays >= 0.079 here (mu_floor_time_s reports it)
    # k: Fig. 17's gradients (-0.00001, -0.000015, unit not printed) read per rpm of slip and
    # converted at K2's mean friction radius R' = 0.06897 m (1 rpm = 0.007223 m/s): early
    # -1.0e-5/rpm, final -1.5e-5/rpm, metaphase the midpoint [est: stage assignment of the two
    # printed values]. mu_s, mu_k: reference [est]. alpha_s_per_m is derived by the loader,
    # alpha = -k/(mu_s - mu_k) (0.0920, 0.0692, 0.0594 s/m), so eq. (10) and (11) share the
    # gradient at zero slip (docs/mesh-and-friction.md). The reference's steeper k
    # (-0.002/-0.004/-0.006): problems/sedan_dct6_refk.yaml.
    stages:
      - {name: early,     life_start_km: 0,      life_end_km: 100000, mu_s: 0.14,  k_per_mps: -0.001384, mu_k: 0.125}
      - {name: metaphase, life_start_km: 100000, life_end_km: 200000, mu_s: 0.125, k_per_mps: -0.001731, mu_k: 0.100}
      - {name: final,     life_start_km: 200000, life_end_km: 300000, mu_s: 0.11,  k_per_mps: -0.002077, mu_k: 0.075}

clutches:
  - name: odd              # K1, outer pack: gears 1, 3, 5, R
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
  - name: even             # K2, inner pack: gears 2, 4, 6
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
  # line_of_action_angle_deg [est]: where each mesh sits around its gears
  # backlash_um [est]: normal backlash j_n ~ 4.5 % of the normal module, inside the 3-6 %-of-module
  # rule for new gears (docs/model.md): m_n 2.25 mm -> 100 um, 2.75 mm -> 125 um, 2.0 mm -> 90 um
  - {name: gear1, driver: g1_pinion,  driven: g1_wheel,  driver_teeth: 13, driven_teeth: 45, normal_module_mm: 2.25,
     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
     damping_ratio: 0.07, backlash_um: 100, line_of_action_angle_deg: 20, te_amplitude_m: [5.0e-6, 1.5e-6], te_phase_rad: [0.0, 0.7]}
  - {name: gear2, driver: g2_pinion,  driven: g2_wheel,  driver_teeth: 20, driven_teeth: 41, normal_module_mm: 2.25,
     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
     damping_ratio: 0.07, backlash_um: 100, line_of_action_angle_deg: 20, te_amplitude_m: [5.0e-6, 1.5e-6], te_phase_rad: [0.0, 0.7]}
  # both final-drive pinions use the FD1 teeth 17/70 (reference: keeps 1st/2nd overall at 14.25/8.44)
  - {name: fd1, driver: fd1_pinion, driven: diff_ring, driver_teeth: 17, driven_teeth: 70, normal_module_mm: 2.75,
     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
     damping_ratio: 0.07, backlash_um: 125, line_of_action_angle_deg: 20, te_amplitude_m: [6.0e-6, 2.0e-6], te_phase_rad: [0.0, 1.1]}
  - {name: fd2, driver: fd2_pinion, driven: diff_ring, driver_teeth: 17, driven_teeth: 70, normal_module_mm: 2.75,
     pressure_angle_deg: 20, single_pair_stiffness_n_per_m: 2.8e8, double_pair_stiffness_n_per_m: 4.5e8,
     damping_ratio: 0.07, backlash_um: 125, line_of_action_angle_deg: 140, te_amplitude_m: [6.0e-6, 2.0e-6], te_phase_rad: [0.4, 1.5]}

engine:
  body: engine
  # map generated by tools/engine_map.py from the reference part-load law
  speed_axis_rpm: [750, 1000, 1250, 1500, 2000, 3000, 4200, 4500, 5000, 5500, 6200, 6500]
  map:
    - throttle: 0.0
      torque_nm: [-15.0, -16.0, -17.0, -18.0, -20.0, -24.0, -28.8, -30.0, -32.0, -34.0, -36.8, -38.0]
    - throttle: 0.1
      torque_nm: [5.9, 11.3, 18.2, 23.6, 21.9, 18.5, 14.5, 12.7, 7.9, 3.1, -2.9, -6.5]
    - throttle: 0.2
      torque_nm: [25.5, 36.8, 51.2, 62.5, 61.1, 58.3, 54.9, 52.6, 45.2, 37.8, 28.9, 23.0]
    - throttle: 0.3
      torque_nm: [43.7, 60.5, 81.7, 98.5, 97.4, 95.2, 92.4, 89.6, 79.8, 69.9, 58.3, 50.3]
    - throttle: 0.4
      torque_nm: [60.4, 82.3, 109.8, 131.6, 130.8, 129.0, 126.9, 123.6, 111.5, 99.5, 85.4, 75.4]
    - throttle: 0.5
      torque_nm: [75.5, 101.9, 135.1, 161.6, 160.9, 159.6, 158.0, 154.3, 140.2, 126.2, 109.8, 98.0]
    - throttle: 0.6
      torque_nm: [88.8, 119.4, 157.6, 188.1, 187.7, 186.8, 185.6, 181.5, 165.7, 149.8, 131.5, 118.1]
    - throttle: 0.8
      torque_nm: [109.7, 146.6, 192.7, 229.6, 229.4, 229.1, 228.8, 224.1, 205.4, 186.8, 165.3, 149.5]
    - throttle: 1.0
      torque_nm: [120.0, 160.0, 210.0, 250.0, 250.0, 250.0, 250.0, 245.0, 225.0, 205.0, 182.0, 165.0]
  torque_time_constant_s: 0.05
  intervention:
    enabled: true
    kp_nm_per_radps: 1.5        # [est] tuned in docs/model.md
    ki_nm_per_rad: 15.0
    kd_nms2_per_rad: 0.0
    max_reduction_nm: 60.0
    sync_time_s: 0.30

vehicle:
  body: wheels
  mass_kg: 1500
  wheel_radius_m: 0.305
  drag_coefficient: 0.30
  frontal_area_m2: 2.2
  air_density_kg_m3: 1.206
  rolling_resistance_coefficient: 0.012
  road_grade_rad: 0.0

shift:
  from_gear: "1"
  to_gear: "2"
  off_going_clutch: odd
  on_coming_clutch: even
  # upshift schedule [est]: vehicle speed at which 1->2 is commanded, by throttle
  schedule_throttle:  [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
  schedule_speed_kmh: [10,  15,  20,  26,  32,  38]
  throttle: 0.4
  holding_pressure_bar: 8.0
  off_going_step_margin: 1e8
  off_going_release_rate_bar_per_s: 20
  fill_pressure_bar: 4.0
  fill_time_s: 0.08
  rise_rate_bar_per_s: {min: 5,   max: 40,  nominal: 20,  levels: [10, 20, 35]}
  max_pressure_bar:    {min: 3.0, max: 8.0, nominal: 5.5, levels: [4.0, 5.5, 7.0]}
  settle_time_s: 0.30
  post_shift_time_s: 0.30
  max_shift_time_s: 2.0

initial:
  mode: from_schedule

solver:
  integrator_full: erk           # ARKODE ERKStep, Cash-Karp 4(5): fewest RHS evaluations at full fidelity
  integrator_fast: bdf
  rtol: 1.0e-5
  atol_angle_rad: 1.0e-8
  atol_speed_radps: 1.0e-6
  atol_displacement_m: 1.0e-10
  output_interval_s: 2.0e-4
  max_steps: 500000
  max_order: 4                  # BDF (fast fidelity) and Adams; not used by erk
  full_tolerance_factor: 20     # full fidelity: rtol 2e-4 and atols x 20, within the bench's accuracy (results/bench_simulate.md)
  lock_stabilisation_s: 1.0e-3

metrics:
  stick_slip_hysteresis_radps: 1.0
  sensor_sample_hz: 500
  sensor_cutoff_hz: 150
  engagements_per_km: 4.805     # 58 even-clutch engagements per 12.07 km UDDS cycle

# Calibration run (docs/problem-format.md#calibration). Every value here is the default,
# written out so the file documents the run, except the label map and the torque levels (without
# them: default label names, and one level at the shift's own throttle).
calibration:
  # cost = sum of weight * metric / reference (dimensionless)
  weights:
    hub_speed_std: 0.4          # on-coming hub speed oscillation
    stick_slip: 0.2
    friction_loss: 0.2
    shift_time: 0.2
  reference:                    # a metric equal to its reference contributes its weight
    hub_speed_std_rpm: 150
    stick_slip_count: 5
    friction_loss_J: 3000
    shift_time_s: 0.4
  limits:                       # a calibration beyond either limit is infeasible
    max_friction_loss_J: 6000
    max_shift_time_s: 0.8       # <= shift.max_shift_time_s
  dense_grid: [25, 25]          # "grid" method: rise rate x max pressure points
  # clutch life at which a calibration is searched: one table row each, every 25 000 km
  # (below 50 000 and above 250 000 km the life law holds the early / final stage: those
  # points share the stage's search, so 13 points cost 9 searches)
  life_points_km: [0, 25000, 50000, 75000, 100000, 125000, 150000, 175000, 200000, 225000, 250000, 275000, 300000]
  method: nlopt                 # grid, ipopt, nlopt or nlopt:<NLopt algorithm>
  fidelity: full                # full: all mesh harmonics, TE, bearing DOFs (fast: within 2.3 % on the paper's grid at 1/8 of the cost, results/fidelity.md)
  max_evaluations: 60           # simulations per life point
  time_limit_s: 900             # wall time per life point
  seed: 20201
  stick_slip_soft_scale_radps: 1.0  # = metrics.stick_slip_hysteresis_radps
  failure_penalty: 100          # cost of a simulation that fails (solver failure); a shift that does not synchronise is infeasible instead
  table_prefix: DCT_K2          # start of every table and label name (K2: the on-coming clutch)
  label_map: sedan_dct6.labels.yaml  # ECU label names, axes, units, limits, resolution (docs/tables.md)
  # The maps' torque axis: engine torque at the shift command (part load at throttle 0.2, the
  # shift's own 0.4, and near the 237 N m the engine gives at full throttle at its upshift).
  # Each level's friction-loss reference scales with the slip energy, input torque x engine speed
  # at the upshift (1 859, 2 479, 3 960 rpm): 1 000, 3 000 and 8 500 J; every limit is twice its
  # reference, so a shift's loss counts against what that load needs (docs/calibration.md).
  torque_levels:
    - {input_torque_Nm: 60,  reference: {friction_loss_J: 1000}, limits: {max_friction_loss_J: 2000}}
    - {input_torque_Nm: 130, reference: {friction_loss_J: 3000}, limits: {max_friction_loss_J: 6000}}
    - {input_torque_Nm: 230, reference: {friction_loss_J: 8500}, limits: {max_friction_loss_J: 17000}}
  torque_reserve_factor: 1.2    # clutch capacity at the maximum pressure / input torque at the end of the shift
  smoothing_weight: 0.02        # penalty on (change / range)^2 between life neighbours
