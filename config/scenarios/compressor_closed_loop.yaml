# Internal (fluid-power) control of the AC compressor, thesis 4.1.5 and 6.3: the controller sets the
# stroke so that the fluid power follows ac_cooling_demand x maximum fluid power (full stroke at
# compressor.control_reference_speed_rpm).  Cooling-demand steps at idle-plus speed raise and lower
# the torque; then at constant demand an engine-speed ramp lowers it (the same fluid power needs a
# smaller stroke at higher speed).  From 6.5 s to 8.5 s the engine ECU limits the compressor's mean
# torque to 5 Nm (1000 Nm = no limit).
# Run: auxhil simulate config/scenarios/compressor_closed_loop.yaml --out out/closed_loop
description: "compressor internal control: cooling-demand steps, engine-speed ramp, torque limit (hil)"
duration_s: 24.0
fidelity: hil
config: ../default.yaml
overrides:
  compressor.control: internal
inputs:
  engine_speed_rpm: [[0, 1000], [14, 1000], [20, 3000]]
  ac_clutch: [[0, 0], [0.5, 0], [0.5, 1]]
  ac_cooling_demand: [[0, 0.3], [4, 0.3], [4, 0.7], [9, 0.7], [9, 0.5]]
  ac_torque_limit_nm: [[0, 1000], [6.5, 1000], [6.5, 5], [8.5, 5], [8.5, 1000]]
