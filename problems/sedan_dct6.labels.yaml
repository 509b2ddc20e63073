# Label map of problems/sedan_dct6.yaml: the ECU names, axes, units, physical limits and
# resolution the calibration tables (calibration.dcm, calibration.cdfx) follow.
# Format: docs/tables.md, "Label map". K2 is the on-coming clutch of the 1->2 upshift.
format: dctcal-label-map
format_version: 1
axes:
  input_torque:            # the maps' X axis and the stage curves' axis
    name: DCT_K2_InputTorque_Ax
    unit: Nm
    points: 3              # the problem's input-torque levels
    kind: shared           # DCM STUETZSTELLENVERTEILUNG, CDFX COM_AXIS
  life:                    # the maps' Y axis
    name: DCT_K2_Life_Ax
    unit: km
    points: 13             # 0 .. 300 000 km in 25 000 km steps
    kind: shared
outputs:
  rise_rate_map:
    name: DCT_K2_RiseRate_Map
    unit: bar/s
    limits: [0.0, 100.0]
    resolution: 0.1
  max_pressure_map:
    name: DCT_K2_MaxPressure_Map
    unit: bar
    limits: [0.0, 20.0]
    resolution: 0.01
  rise_rate_stage_curve:   # one curve over input torque per life stage
    name: DCT_K2_RiseRate_{stage}
    unit: bar/s
    limits: [0.0, 100.0]
    resolution: 0.1
  max_pressure_stage_curve:
    name: DCT_K2_MaxPressure_{stage}
    unit: bar
    limits: [0.0, 20.0]
    resolution: 0.01
