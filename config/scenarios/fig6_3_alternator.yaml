# Thesis Figure 6.3 (6.1.2): alternator torque and current at load changes.  Engine at
# 1500 rpm (alternator 4500 rpm); the load drops from 1800 W to 900 W at 3 s (lamps, rear
# window heater and windows off) and rises by 300 W at 7 s (an electric heater).  The torque
# follows the load; the regulator holds 14.3 V.
# Run: auxhil simulate config/scenarios/fig6_3_alternator.yaml --out out/fig6_3
description: "thesis Figure 6.3: alternator torque and current at load changes"
duration_s: 10.0
fidelity: hil
config: ../default.yaml
overrides:
  battery.initial_soc: 0.95
  battery.initial_polarization_v: 1.6
inputs:
  engine_speed_rpm: 1500.0
  electrical_load_w: [[0, 1800], [3, 1800], [3, 900], [7, 900], [7, 1200], [10, 1200]]
  alternator_setpoint_v: 14.3
