# LIN set-point steps: the ECU raises the alternator's target voltage from 13.8 V to 14.8 V at
# 2 s (charge the battery: the torque rises at once, LRC is off) and lowers it to 12.8 V at 6 s,
# below the battery's EMF: the regulator switches the field off, the torque drops to friction,
# the battery carries the 900 W load and its voltage falls towards the set point.  Engine at
# 1500 rpm.  The set point is quantised to 0.1 V and clamped to 10.6-16.0 V.
# Run: auxhil simulate config/scenarios/alternator_lin_setpoint.yaml --out out/alt_lin
description: "alternator LIN set-point steps"
duration_s: 10.0
fidelity: hil
config: ../default.yaml
overrides:
  battery.initial_soc: 0.95
  battery.initial_polarization_v: 1.2
inputs:
  engine_speed_rpm: 1500.0
  electrical_load_w: 900.0
  alternator_setpoint_v: [[0, 13.8], [2, 13.8], [2, 14.8], [6, 14.8], [6, 12.8], [10, 12.8]]
