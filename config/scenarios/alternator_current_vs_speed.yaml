# Alternator output current versus speed at full excitation, as on a test bench (ISO 8854
# style): the battery is replaced by a stiff 13.5 V source (flat open-circuit voltage, 1 mOhm,
# no polarisation), the LIN set point is 16 V, so the regulator stays at full duty over the
# whole slow speed ramp (engine 200 -> 4000 rpm, alternator 600 -> 12000 rpm over 38 s).
# Plot alt_current_a against engine_speed_rpm x 3: zero below cut-in (~1200 rotor rpm), a
# steep rise, flattening toward the rated ~150 A near 6000 rotor rpm.  The alternator torque
# rises to its peak just above cut-in and falls as the speed rises.
# Run: auxhil simulate config/scenarios/alternator_current_vs_speed.yaml --out out/alt_ivn --every 10
description: "alternator output current versus speed at full excitation (13.5 V bench source)"
duration_s: 38.0
fidelity: hil
config: ../default.yaml
overrides:
  battery.ocv_v: [13.5, 13.5, 13.5, 13.5, 13.5]   # a bench voltage source instead of the battery
  battery.series_resistance_ohm: 0.001
  battery.polarization_charge_ohm: 0.0
  battery.polarization_discharge_ohm: 0.0
inputs:
  engine_speed_rpm: [[0, 200], [38, 4000]]
  electrical_load_w: 0.0
  alternator_setpoint_v: 16.0
