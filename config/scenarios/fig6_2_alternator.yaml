# Thesis Figure 6.2 (6.1.2): alternator torque and current when the engine speed rises at a
# fixed electrical load.  Engine speed steps 0 -> 1000 rpm at t = 0 (alternator 3000 rpm with
# the belt ratio 3), then ramps to 2200 rpm (6600 rotor rpm) between 3 and 6 s.  The torque
# falls as the speed rises (the same power at a higher speed), the current settles after the
# step.  The battery starts near charge equilibrium at 14.3 V (about 10 A of acceptance).
# Run: auxhil simulate config/scenarios/fig6_2_alternator.yaml --out out/fig6_2
#      (--fidelity mil shows the in-cycle ripple: slower)
description: "thesis Figure 6.2: alternator torque and current at engine speed increases"
duration_s: 10.0
fidelity: hil
config: ../default.yaml
overrides:
  battery.initial_soc: 0.95              # a charged battery ...
  battery.initial_polarization_v: 1.6    # ... near equilibrium at 14.3 V: no initial recharge
inputs:
  engine_speed_rpm: [[0, 0], [0, 1000], [3, 1000], [6, 2200], [10, 2200]]
  electrical_load_w: 1200.0
  alternator_setpoint_v: 14.3
