# Internal (fluid-power) control of the AC compressor, thesis 4.1.5 and 6.3: the controller sets the
# stroke so that the fluid power follows ac_cooling_demand x maximum fluid power (full stroke at
# compressor.control_reference_speed_rpm).  Cooling-demand steps at idle-plus speed raise and lower
# the torque; then at constant demand an engine-speed ramp lowers it (the same fluid power needs a
# smaller stroke at higher speed).  From 7 s to 10.5 s the engine ECU limits the compressor's mean
# torque to 5 Nm (1000 Nm = no limit); the stroke command drops at once, the swash angle follows
# with compressor.swash_time_constant_s, so the torque reaches the limit within about 1.5 s.
# Run: auxhil simulate config/scenarios/compressor_closed_loop.yaml --out out/closed_loop
description: "compressor internal control: cooling-demand steps, engine-speed ramp, torque limit (hil)"
duration_s: 26.0
fidelity: hil
config: ../default.yaml
overrides:
  compressor.control: internal
inputs:
  engine_speed_rpm: [[0, 1000], [16, 1000], [22, 3000]]
  ac_clutch: [[0, 0], [0.5, 0], [0.5, 1]]
  ac_cooling_demand: [[0, 0.3], [4, 0.3], [4, 0.7], [12, 0.7], [12, 0.5]]
  ac_torque_limit_nm: [[0, 1000], [7, 1000], [7, 5], [10.5, 5], [10.5, 1000]]
