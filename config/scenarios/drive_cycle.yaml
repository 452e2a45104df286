# A 60 s drive cycle for the built-in ECU emulator of `auxhil run` (and for `auxhil ecu`,
# `auxhil simulate`).  `auxhil run` plays it in a loop: after 60 s it starts again at t = 0
# (every value is back at its t = 0 value by then, so the loop has no jump).
# Times in s; units in the input names.  The values are estimates of a compact car's
# urban cycle (idle, pull-away, cruise, braking, parking manoeuvre), not measurements.
description: "urban drive cycle: idle, pull-away with AC, cruise, braking, parking manoeuvre (estimate)"
duration_s: 60.0
fidelity: hil
config: ../default.yaml
inputs:
  # idle, pull-away at 5 s, shift points, cruise at 2200 rpm, braking at 38 s, idle from 45 s
  engine_speed_rpm: [[0, 800], [5, 800], [8, 2800], [9, 1900], [12, 3000], [13, 2200], [30, 2400],
                     [38, 2400], [42, 1200], [45, 800], [60, 800]]
  # lights and blower on at 3 s, rear-window heater 20-35 s, back to base load at the end
  electrical_load_w: [[0, 600], [3, 600], [3, 1200], [20, 1200], [20, 1900], [35, 1900], [35, 1200],
                      [55, 1200], [55, 600], [60, 600]]
  alternator_setpoint_v: [[0, 14.3], [25, 14.3], [25, 13.8], [40, 13.8], [40, 14.3], [60, 14.3]]
  alternator_lrc_s: 2.5
  # AC clutch engaged 10-50 s; the control valve opens to 70 % and backs off at cruise
  ac_clutch: [[0, 0], [10, 0], [10, 1], [50, 1], [50, 0], [60, 0]]
  ac_duty: [[0, 0], [10, 0], [14, 0.7], [30, 0.7], [34, 0.4], [50, 0.4], [50, 0], [60, 0]]
  ac_cooling_demand: [[0, 0], [10, 0], [12, 0.6], [50, 0.6], [50, 0], [60, 0]]
  # steering: a few lane changes while cruising, a parking manoeuvre (high torque at idle) at 47-57 s
  steering_torque_nm: [[0, 0], [16, 0], [17, 2], [18, -2], [19, 0], [27, 0], [28, 3], [29, 0],
                       [47, 0], [48, 6], [51, 6], [52, -6], [56, -6], [57, 0], [60, 0]]
  # speed-sensitive assist (thesis 2.3.2: low duty = bypass open = less assist): the ECU
  # keeps the valve closed (full assist) at low speed and parking, opens it partly at speed
  pump_valve_duty: [[0, 1], [13, 1], [15, 0.4], [38, 0.4], [42, 1], [60, 1]]
