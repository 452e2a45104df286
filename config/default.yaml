# auxhil default parameters.
#
# Every value carries its unit (in the key name, or in the comment where the
# key is a count or a ratio) and where it comes from: a thesis section
# ("thesis 5.2.2" = Olsen, LiTH-ISY-EX-3566-2005), a data sheet, or
# "estimate: why".  SI units unless the key name says otherwise.
# Override any value by dotted key: `auxhil simulate S.yaml --set pump.vanes=12`.

runtime:
  frame_s: 0.0016          # s; thesis 5.2: the dSPACE HiL step time
  mil_step_s: 0.00002      # s; estimate: 20 us resolves the pump's 10-vane ripple (~0.35 deg/step at 6000 rpm)
  overrun_policy: skip     # skip | stop; thesis 5.2: an overrun is an error on dSPACE, here skipping keeps a bench rig alive
  spin_s: 0.0              # s; estimate: 0 (sleep only); 0.0002 trims wake-up jitter on a loaded PREEMPT_RT host
  realtime_priority: 0     # 1..99, 0 = normal; estimate: 80 on a rig (below the CAN IRQ threads at 90 in PREEMPT_RT)
  cpu_affinity: []         # CPU numbers, [] = all; estimate: pin to an isolated core on a rig (isolcpus)
  lock_memory: false       # mlockall; estimate: true on a rig (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)
  gc_freeze: true          # gc.freeze() after start-up; estimate: keeps full collections out of the frames
  stats_interval_s: 10.0   # s; estimate: a frame-statistics log line every 10 s
  status_interval_s: 1.0   # s; issue 5: one-line live status on stderr every second
  watchdog_max_overruns: 10  # count per status interval; estimate: above 1 % of frames the loop is not healthy

belt:
  compressor_speed_ratio: 1.5   # -; thesis 5.2.1: compressor pulley 1.5 x crank (speed ratio, DESIGN note 1)
  alternator_speed_ratio: 3.0   # -; thesis 5.2.2: pulley ratio 3
  pump_speed_ratio: 1.2         # -; estimate: typical HPAS pump pulley (thesis gives none for the pump)
  mode: speed                   # speed | torque; thesis 4.1 drives by speed, Chapter 8 proposes torque
  inertia_enabled: true         # add the device rotors' J dw/dt (thesis Chapter 8)
  engine_inertia_kg_m2: 0.25    # kg m^2; estimate: crank + flywheel of a 2 L engine, 0.15-0.3 typical
  speed_filter_s: 0.02          # s; estimate: filtered speed derivative, about two 100 Hz speed samples
  initial_speed_rpm: 800.0      # rpm; estimate: idle speed, used in torque mode only

# Values every plant input takes when neither the scenario nor the bus sets it.
inputs:
  engine_speed_rpm: 800.0        # rpm; estimate: idle
  engine_torque_nm: 0.0          # Nm; torque mode only
  electrical_load_w: 600.0       # W; estimate: base load of a car with lights off
  alternator_setpoint_v: 14.3    # V; data sheet: typical LIN regulator default regulation voltage
  alternator_lrc_s: 0.0          # s; LRC off
  alternator_exc_limit_a: 7.5    # A; estimate: field current of a 150 A machine at full excitation
  ac_clutch: 0.0                 # 0/1; AC off
  ac_duty: 0.0                   # 0..1; minimum stroke
  ac_cooling_demand: 0.0         # 0..1
  pump_valve_duty: 0.0           # 0..1; valve open
  steering_torque_nm: 0.0        # Nm; straight ahead
  ac_torque_limit_nm: null       # Nm; null = no limit
  alternator_lin_age_s: 0.0      # s; offline runs: the LIN set point is always fresh

# Buses the daemon opens (python-can). `auxhil run --interface/--channel` override the main bus.
bus:
  interface: virtual       # python-can interface; DESIGN.md "Buses": virtual for the demo, socketcan on a rig
  channel: auxhil          # virtual channel name (vcan0 / can0 with socketcan)
  bitrate: 500000          # bit/s; estimate: 500 kbit/s powertrain CAN (SocketCAN takes the link's own setting)
  lin_interface: null      # null = LIN-over-CAN frames share the main bus; DESIGN.md "Buses": slLIN may be separate
  lin_channel: null        # e.g. sllin0 when lin_interface is socketcan
  drain_max_frames: 512    # count per frame; estimate: 320 k frames/s, above any 1 Mbit/s bus's ~8 k frames/s
  send_retries: 1          # count; estimate: one immediate retry, then drop (the next cycle sends a fresh value)
  lost_after_failures: 50  # count; estimate: 50 failed sends in a row (~0.1 s of traffic) = interface lost
  reopen_backoff_s: 0.1    # s; estimate: first reopen after 0.1 s
  reopen_backoff_max_s: 5.0  # s; estimate: back off to at most one attempt per 5 s

# Hydraulic power steering vane pump (thesis 2.3, 4.3; docs/pump.md).  The thesis
# gives no numbers ("estimated from pictures", 6.1.3): the geometry below is a
# typical ~10 cm3/rev HPAS pump; pressures gauge (over the vented reservoir).
pump:
  vanes: 10                      # count N; thesis 2.3.2: "usually 10"
  efficiency: 0.85               # - eta of (4.38); estimate: vane pump overall efficiency 0.8-0.9
  friction_coefficient: 0.05     # - mu_f of (4.46); thesis 4.3.2: 0.01-0.1 for lubricated steel/steel
  rotor_radius_m: 0.0215         # m L_1 (also the chamber's semi-minor axis); estimate: ~10 cm3/rev pump
  chamber_major_radius_m: 0.0245 # m L_2; estimate: 3 mm vane stroke, gives 9.7 cm3/rev with the values here
  chamber_depth_m: 0.012         # m b_l; estimate: rotor width of a ~10 cm3/rev pump
  vane_length_m: 0.010           # m L_v radial; estimate: > 3 mm stroke, keeps the vane well in its slit
  vane_mass_kg: 0.0017           # kg m_v; estimate: steel 7850 kg/m3 x 10 x 12 x 1.8 mm
  inlet_open_deg: 18.0           # deg phi_1 (second chamber +180); estimate: zero-lap timing for N = 10,
  inlet_close_deg: 72.0          # deg phi_2;   the seal meets the inlet only while it swells and the
  outlet_open_deg: 108.0         # deg phi_3;   outlet only while it shrinks (lands = one pitch, 36 deg)
  outlet_close_deg: 162.0        # deg phi_4
  port_area_m2: 1.0e-4           # m2 A_b of (4.56) when a seal fully faces a port; estimate: kidney ports in both side plates
  discharge_coefficient: 0.7     # - C_d of (4.56); estimate: sharp-edged orifice 0.6-0.7
  oil_density_kg_m3: 870.0       # kg/m3 rho; data sheet: power steering fluid / ATF at 40 C, 850-870
  oil_bulk_modulus_pa: 1.4e+9    # Pa beta of (4.54); data sheet: mineral hydraulic oil 1.4-1.6 GPa, air-free
  intake_pressure_bar: 0.0       # bar gauge p_l; estimate: inlet at the vented reservoir (thesis 6.1.3: "typical")
  cavitation_pressure_bar: -0.95 # bar gauge; estimate: air release near 0.05 bar absolute, the seal floor
  standby_pressure_bar: 4.0      # bar gauge; estimate: open-centre gear at 8 L/min, wheel released (2-5 typical)
  boost_torque_nm: [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]         # Nm |steering torque|; thesis 2.3.1 boost curve [13], estimate
  boost_pressure_bar: [0.0, 2.0, 8.0, 20.0, 40.0, 70.0, 110.0] # bar assist pressure at those torques; estimate: typical HPAS curve
  relief_pressure_bar: 100.0     # bar gauge; estimate: HPAS relief valves 90-120 bar
  flow_limit_l_min: 8.0          # L/min; estimate: HPAS flow-control valves regulate 7-10 L/min
  bypass_area_m2: 3.0e-6         # m2 ECU bypass valve fully open (thesis 2.3.2); estimate: open at standby it takes 1/3 of the flow
  valve_time_constant_s: 0.02    # s solenoid lag; estimate: L/R of a small proportional solenoid (thesis 2.3.2: "not instantaneous")
  inertia_kg_m2: 1.2e-3          # kg m2 rotor + vanes + pulley; estimate: 0.5 kg pulley of 130 mm dominates
  pressure_model: ode            # ode | profile; mil seal pressure from (4.57) or the prescribed profile (4.58)
  mil_max_angle_step_deg: 1.0    # deg; estimate: 36 substeps per vane pitch resolve the ripple's first harmonics
