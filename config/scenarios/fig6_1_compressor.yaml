# Thesis Figure 6.1 (6.1.1): AC compressor torque and fluid power at 1800 rpm under steps of the
# stroke command, high-resolution (mil) model: the 7-piston in-cycle torque ripple is resolved.
# External control: ac_duty is the control-valve PWM, mapped to a stroke by the characteristic
# compressor.duty_points / stroke_points (0.2 -> 3 %, 0.8 -> 100 %, linear between); the swash angle follows with
# compressor.swash_time_constant_s.  The clutch engages at 0.1 s (engagement transient, then lock).
# Run: auxhil simulate config/scenarios/fig6_1_compressor.yaml --out out/fig6_1 --every 10
description: "thesis Fig. 6.1: compressor torque and fluid power at 1800 rpm, steps of the stroke command (mil)"
duration_s: 6.0
fidelity: mil
config: ../default.yaml
overrides:
  compressor.control: external
inputs:
  engine_speed_rpm: 1800
  ac_clutch: [[0, 0], [0.1, 0], [0.1, 1]]
  # stroke command steps: duty 0.5, 0.8, 0.35, 0.65 -> stroke 51 %, 100 %, 27 %, 76 %
  ac_duty: [[0, 0.5], [1.5, 0.5], [1.5, 0.8], [3.0, 0.8], [3.0, 0.35], [4.5, 0.35], [4.5, 0.65]]
