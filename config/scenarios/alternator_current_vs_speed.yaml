# Alternator output current versus speed at full excitation.  A slow engine speed ramp
# (200 -> 4000 rpm, alternator 600 -> 12000 rpm over 38 s) with a 4 kW load that no
# alternator of this size meets: the regulator stays at full duty, the battery supplies the
# rest.  Plot alt_current_a against engine_speed_rpm x 3: zero below cut-in (~1200 rotor
# rpm), a steep rise, flattening toward the rated ~150 A near 6000 rotor rpm (the current
# is somewhat lower than the 14 V bench curve because the B+ voltage sags to ~12 V and the
# field current with it).
# Run: auxhil simulate config/scenarios/alternator_current_vs_speed.yaml --out out/alt_ivn --every 10
description: "alternator output current versus speed at full excitation"
duration_s: 38.0
fidelity: hil
config: ../default.yaml
inputs:
  engine_speed_rpm: [[0, 200], [38, 4000]]
  electrical_load_w: 4000.0
  alternator_setpoint_v: 16.0
