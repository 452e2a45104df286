# Thesis Figure 6.4 (6.1.3): the power steering pump's in-cycle torque, with the static
# torque of (4.39) for comparison (column pump_static_torque_nm).  High-resolution models.
# The thesis gives no operating point; this one is an estimate: engine at 1000 rpm (pump
# 1200 rpm with the shipped belt ratio, 20 rev/s, vane pass 200 Hz), a steady 4 Nm on the
# wheel (boost curve: 40 bar assist + 4 bar standby), ECU bypass valve closed.
# Run: auxhil simulate config/scenarios/fig6_4_pump.yaml --out out/fig6_4
description: "thesis Figure 6.4: in-cycle pump torque vs the static torque of (4.39)"
duration_s: 0.1
fidelity: mil
step_s: 0.00002
config: ../default.yaml
overrides:
  inputs.pump_valve_duty: 1.0    # start with the valve already closed (no solenoid transient)
inputs:
  engine_speed_rpm: 1000.0
  steering_torque_nm: 4.0
  pump_valve_duty: 1.0
