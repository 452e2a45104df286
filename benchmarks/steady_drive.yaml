# A steady operating point for the built-in ECU of the frame benchmarks (control_daemon.py,
# dashboard_bench.py): the drive cycle's cruise with the AC on, held.  The frame's compute time depends
# on the operating point (the compressor engaged costs more than idle): with the drive cycle, arms
# or phases that cover different parts of it differ by that alone.
description: "cruise at 2200 rpm, AC engaged, lights and blower on, held (benchmarks)"
duration_s: 60.0
fidelity: hil
config: ../config/default.yaml
inputs:
  engine_speed_rpm: 2200
  electrical_load_w: 1200
  alternator_setpoint_v: 14.3
  alternator_lrc_s: 2.5
  ac_clutch: 1
  ac_duty: 0.7
  ac_cooling_demand: 0.6
  steering_torque_nm: 0
  pump_valve_duty: 0.4
