# auxhil default parameters.
#
# Every value carries its unit (in the key name, or in the comment where the
# key is a count or a ratio) and where it comes from: a thesis section
# ("thesis 5.2.2" = Olsen, LiTH-ISY-EX-3566-2005), a data sheet, or
# "estimate: why".  SI units unless the key name says otherwise.
# Override any value by dotted key: `auxhil simulate S.yaml --set pump.vanes=12`.

runtime:
  frame_s: 0.0016          # s; [1e-5, 1] (range: 10 us is below one CAN frame's time, 1 s above any ECU cycle); thesis 5.2: the dSPACE HiL step time
  mil_step_s: 0.00002      # s; [1e-7, 1e-2] (range: resolves a 10-vane pump ripple up to 10 x 8000 rpm at the low end); estimate: 20 us resolves the pump's 10-vane ripple (~0.35 deg/step at 6000 rpm)
  overrun_policy: skip     # skip | stop; thesis 5.2: an overrun is an error on dSPACE, here skipping keeps a bench rig alive
  spin_s: 0.0              # s; [0, 0.01] (range: and below frame_s); estimate: 0 (sleep only); 0.0002 trims wake-up jitter on a loaded PREEMPT_RT host
  warmup_s: 0.0003         # s; [0, 0.01] (range: and below half of frame_s); measured (benchmarks/sleep_penalty.py): a rehearsed plant step 0.3 ms ahead, then a spin, removes the VM's 2-3x wake-up penalty; 0 = sleep to the deadline
  realtime_priority: 0     # 1..99, 0 = normal; [0, 99] (range: sched(7): SCHED_FIFO priorities 1-99); estimate: 80 on a rig (below the CAN IRQ threads at 90 in PREEMPT_RT)
  cpu_affinity: []         # CPU numbers, [] = all; [0, 8191] (range: each; Linux builds for at most 8192 CPUs, NR_CPUS of MAXSMP); estimate: pin to an isolated core on a rig (isolcpus); measured on a 2-vCPU VM beside 2 burners at SCHED_FIFO 80: pinning alone changes the frame p99 by < 3 % (docs/reliability.md)
  lock_memory: false       # mlockall; estimate: true on a rig (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity); measured: 1.6 % of frames take a minor page fault, 7 of the slowest 175 (docs/reliability.md), so off by default
  gc_freeze: true          # gc.freeze() after start-up, automatic collector off, young generations collected between frames once a beat; measured: no collection inside a frame
  stats_interval_s: 10.0   # s; [0, 86400] (range: at most one line a day); estimate: a frame-statistics log line every 10 s
  status_interval_s: 1.0   # s; [0, 86400] (range: at most one line a day); one-line live status on stderr every second
  watchdog_max_overruns: 10  # count per status interval; [0, 1000000] (range: count); estimate: above 1 % of frames the loop is not healthy (STATUS=, status line)
  watchdog_strict: false   # true = also stop feeding systemd's watchdog while unhealthy; false = the watchdog means liveness only
  catchup_max_steps: 2     # count; [1, 16] (range: 16 steps of 0.1 ms each still fit a 1.6 ms frame); estimate: one extra plant step per frame while behind recovers a 50 % skip rate
  resync_after_s: 0.1      # s; [0, 3600] (range: an hour); estimate: after a stall longer than ~6 frames the plant time jumps, states kept

belt:
  compressor_speed_ratio: 1.5   # -; (0, 10] (range: accessory pulleys run 1-3.5 x crank); thesis 5.2.1: compressor pulley 1.5 x crank (speed ratio)
  alternator_speed_ratio: 3.0   # -; (0, 10] (range: accessory pulleys run 1-3.5 x crank); thesis 5.2.2: pulley ratio 3
  pump_speed_ratio: 1.2         # -; (0, 10] (range: accessory pulleys run 1-3.5 x crank); estimate: typical HPAS pump pulley (thesis gives none for the pump)
  mode: speed                   # speed | torque; thesis 4.1 drives by speed, Chapter 8 proposes torque
  inertia_enabled: true         # add the device rotors' J dw/dt (thesis Chapter 8)
  engine_inertia_kg_m2: 0.25    # kg m^2; (0, 5] (range: a heavy-truck engine with flywheel is 2-4 kg m^2); estimate: crank + flywheel of a 2 L engine, 0.15-0.3 typical
  speed_filter_s: 0.02          # s; (0, 1] (range: beyond 1 s the derivative no longer follows a gear change); estimate: filtered speed derivative, about two 100 Hz speed samples
  initial_speed_rpm: 800.0      # rpm; [0, 8000] (range: standstill to a petrol engine's fuel cut); estimate: idle speed, used in torque mode only
  engine:                       # torque mode only: engine_torque_nm is the indicated torque (docs/daemon.md)
    displacement_m3: 2.0e-3     # m^3; [1e-4, 0.02]; estimate: the 2 L engine of engine_inertia_kg_m2
    fmep_constant_bar: 0.97     # bar; [0, 5]; Heywood 1988 eq. 13.15, SI engines 0.845-2 L: fmep = 0.97 + 0.15 n + 0.05 n^2
    fmep_linear_bar: 0.15       # bar per 1000 rpm; [0, 2]; Heywood 1988 eq. 13.15
    fmep_quadratic_bar: 0.05    # bar per (1000 rpm)^2; [0, 1]; Heywood 1988 eq. 13.15
    rev_limit_rpm: 6500.0       # rpm; [500, 8000]; estimate: petrol engine fuel cut 6000-7000 rpm
    rev_limit_hysteresis_rpm: 200.0   # rpm; [0, 2000]; estimate: fuel returns 100-300 rpm below the cut

# Values every plant input takes when neither the scenario nor the bus sets it.
inputs:
  engine_speed_rpm: 800.0        # rpm; estimate: idle
  engine_torque_nm: 0.0          # Nm; torque mode only
  electrical_load_w: 600.0       # W; estimate: base load of a car with lights off
  alternator_setpoint_v: 14.3    # V; data sheet: typical LIN regulator default regulation voltage
  alternator_lrc_s: 0.0          # s; LRC off
  alternator_lrc_cutoff_rpm: 3000.0  # rotor rpm; estimate: LRC matters around idle (1000 crank rpm x 3)
  alternator_exc_limit_a: 7.5    # A; estimate: field current of a 150 A machine at full excitation
  ac_clutch: 0.0                 # 0/1; AC off
  ac_duty: 0.0                   # 0..1; minimum stroke
  ac_cooling_demand: 0.0         # 0..1
  pump_valve_duty: 0.0           # 0..1; valve open
  steering_torque_nm: 0.0        # Nm; straight ahead
  ac_torque_limit_nm: null       # Nm; null = no limit
  alternator_lin_age_s: 0.0      # s; offline runs: the LIN set point is always fresh
  underhood_temp_c: 25.0         # C, range -40..150; estimate: room-temperature air, the ISO 8854 output-test condition

# Buses the daemon opens (python-can). `auxhil run --interface/--channel` override the main bus.
bus:
  interface: virtual       # python-can interface: virtual for the demo, socketcan on a rig (docs/daemon.md)
  channel: auxhil          # virtual channel name (vcan0 / can0 with socketcan)
  bitrate: 500000          # bit/s; [1000, 8000000] (range: ISO 11898: classic CAN up to 1 Mbit/s, FD interfaces up to 8); estimate: 500 kbit/s powertrain CAN (SocketCAN takes the link's own setting)
  lin_interface: null      # null = LIN-over-CAN frames share the main bus; an slLIN interface may be separate (docs/lin.md)
  lin_channel: null        # e.g. sllin0 when lin_interface is socketcan
  drain_max_frames: 512    # count per frame; [1, 100000] (range: count); estimate: 320 k frames/s, above any 1 Mbit/s bus's ~8 k frames/s
  send_retries: 1          # count; [0, 100] (range: count); estimate: one immediate retry, then drop (the next cycle sends a fresh value)
  lost_after_failures: 50  # count; [1, 1000000] (range: count); estimate: 50 failed sends in a row (~0.1 s of traffic) = interface lost
  reopen_backoff_s: 0.1    # s; [0.001, 3600] (range: an hour at most); estimate: first reopen after 0.1 s
  reopen_backoff_max_s: 5.0  # s; [0.001, 3600] (range: and >= reopen_backoff_s); estimate: back off to at most one attempt per 5 s
  fd: false                # open the main bus for CAN FD (needed when a mapped message is FD; checked at start)
  data_bitrate: null       # bit/s CAN FD data phase; [1000, 16000000] (range: CAN FD transceivers: up to 8, some 16 Mbit/s data phase); null = the interface's default (used only with fd: true)
  kwargs: {}               # further python-can keyword arguments of the interface, e.g. {receive_own_messages: true}

# Which frame signal feeds which plant input, and which output feeds which signal (docs/bus.md).
# Point `databases` at your own ECU's database (DBC, KCD, SYM, ARXML: anything cantools reads)
# and rename messages/signals below; every name is checked at start-up (`auxhil check CONFIG`).
mapping:
  databases: [../dbc/auxhil.dbc]   # paths relative to this file (a LIN database in DBC form, ../dbc/auxhil_lin.dbc, may be added instead of lin)
  # the LIN cluster: its LDF (frames join the databases' messages by name), the slave node the simulator is
  # (it answers the headers of the frames that node publishes), the schedule table the emulated master runs
  lin: {ldf: ../dbc/auxhil_regulator.ldf, node: REG, schedule: Normal}   # LIN 2.1 regulator cluster; null = none
  timeout_cycles: 3.0   # cycle times; [1, 100] (range: less than one cycle times out between two good frames; 100 cycles of a 1 s message is 100 s unnoticed); estimate: three missed frames = the sender is gone (one lost frame is not)
  strict: false         # false = load databases like cantools --no-strict, checking strictly only the messages used here
  cycle_s: {}           # message: s; each [0.0001, 60] (range: 0.1 ms is ~2 classic frames at 1 Mbit/s, 60 s slower than any cyclic message); send period of a message the database gives no GenMsgCycleTime (else 0.1 s, warned)
  # plant input: message, signal, bus (main | lin), factor (plant = factor x signal), timeout_s (s; null =
  # timeout_cycles x cycle time), alive (counter signal; null = none), fallback (plant unit; null = inputs section)
  # ranges of each row: factor [-1e6, 1e6], not 0 (range: unit conversions are 1e-3 mA -> A, 1e3 kW -> W, 0.105 rpm -> rad/s,
  # -1 a sign; 1e6 is the largest SI prefix step a database uses); timeout_s (0, 3600] (range: a sender silent for an
  # hour is gone for any test); fallback within the input's physical range (auxhil.signals.INPUTS, e.g. rpm [0, 8000])
  inputs:   # plant inputs not named here keep their inputs-section values; factor [-1e6, 1e6]; timeout_s (0, 3600]
    engine_speed_rpm: {message: ECU_EngineData, signal: EngineSpeed, bus: main, factor: 1.0, timeout_s: null, alive: EngineData_Alive, fallback: null}       # rpm; dbc/auxhil.dbc 0x100
    engine_torque_nm: {message: ECU_EngineData, signal: EngineTorque, bus: main, factor: 1.0, timeout_s: null, alive: EngineData_Alive, fallback: null}      # Nm
    electrical_load_w: {message: OP_Inputs, signal: ElectricalLoad, bus: main, factor: 1.0, timeout_s: null, alive: OpInputs_Alive, fallback: null}         # W; 0x130
    alternator_setpoint_v: {message: AltControl, signal: AltTargetVoltage, bus: lin, factor: 1.0, timeout_s: null, alive: AltControl_Alive, fallback: null}  # V; dbc/auxhil_regulator.ldf, LIN id 0x29
    alternator_lrc_s: {message: AltControl, signal: AltLrcRamp, bus: lin, factor: 1.0, timeout_s: null, alive: AltControl_Alive, fallback: null}         # s
    alternator_lrc_cutoff_rpm: {message: AltControl, signal: AltLrcCutoffSpeed, bus: lin, factor: 1.0, timeout_s: null, alive: AltControl_Alive, fallback: null}  # rotor rpm
    alternator_exc_limit_a: {message: AltControl, signal: AltExcLimit, bus: lin, factor: 1.0, timeout_s: null, alive: AltControl_Alive, fallback: null}  # A
    ac_clutch: {message: ECU_AcCommand, signal: AcClutch, bus: main, factor: 1.0, timeout_s: null, alive: null, fallback: null}                   # 0/1; 0x110
    ac_duty: {message: ECU_AcCommand, signal: AcValveDuty, bus: main, factor: 1.0, timeout_s: null, alive: null, fallback: null}                  # 0..1
    ac_cooling_demand: {message: ECU_AcCommand, signal: AcCoolingDemand, bus: main, factor: 1.0, timeout_s: null, alive: null, fallback: null}    # 0..1
    ac_torque_limit_nm: {message: ECU_AcCommand, signal: AcTorqueLimit, bus: main, factor: 1.0, timeout_s: null, alive: null, fallback: null}     # Nm; raw maximum = no limit
    pump_valve_duty: {message: ECU_PumpCommand, signal: PumpValveDuty, bus: main, factor: 1.0, timeout_s: null, alive: PumpCommand_Alive, fallback: null}    # 0..1; 0x120
    steering_torque_nm: {message: OP_Inputs, signal: SteeringTorque, bus: main, factor: 1.0, timeout_s: null, alive: OpInputs_Alive, fallback: null}         # Nm
  # simulator message: bus, alive (counter signal), signals (DBC signal: plant output), factors (signal: factor; absent = 1)
  outputs:   # a canonical output the plant lacks (device not built) sends the signal's initial value; factors each [-1e6, 1e6], not 0 (as inputs' factor)
    SIM_Engine: {bus: main, alive: Engine_Alive, signals: {EngineSpeedSim: engine_speed_rpm}, factors: {}}   # 0x200, rpm
    SIM_Torques: {bus: main, alive: null, signals: {AcTorque: ac_torque_nm, AltTorque: alt_torque_nm}, factors: {}}   # 0x201, Nm; E2E P05 (its counter, no alive)
    SIM_LoadTorques: {bus: main, alive: null, signals: {PumpTorque: pump_torque_nm, CrankLoadTorque: crank_load_torque_nm}, factors: {}}   # 0x202, Nm; E2E P05
    SIM_Electrical: {bus: main, alive: Electrical_Alive, signals: {AltCurrent: alt_current_a, BatteryVoltage: battery_voltage_v, BatteryCurrent: battery_current_a, BatterySoc: battery_soc}, factors: {}}   # 0x210, A V A -
    SIM_Alternator: {bus: main, alive: Alternator_Alive, signals: {AltExcCurrent: alt_exc_current_a, AltDuty: alt_duty, AltFlagElectrical: alt_flag_electrical, AltFlagMechanical: alt_flag_mechanical, AltFlagLinTimeout: alt_flag_lin_timeout, AltFlagExcLimit: alt_flag_exc_limit}, factors: {}}   # 0x211, A - and 0/1 flags
    SIM_Compressor: {bus: main, alive: Compressor_Alive, signals: {AcSwashAngle: ac_swash_angle_deg, AcMassFlow: ac_mass_flow_kg_s, AcIndicatedPower: ac_indicated_power_w, AcCoolingCapacity: ac_cooling_capacity_w}, factors: {}}   # 0x220, deg kg/s W W
    SIM_Pump: {bus: main, alive: Pump_Alive, signals: {PumpPressure: pump_pressure_bar, PumpFlow: pump_flow_l_min}, factors: {}}   # 0x230, bar L/min
    AltStatus: {bus: lin, alive: AltStatus_Alive, signals: {AltDutyLin: alt_duty, AltExcCurrentLin: alt_exc_current_a, AltStatFlagElectrical: alt_flag_electrical, AltStatFlagMechanical: alt_flag_mechanical, AltStatFlagLinTimeout: alt_flag_lin_timeout, AltStatFlagExcLimit: alt_flag_exc_limit}, factors: {}}   # LIN id 0x11, answered on the master's header; - A and 0/1 flags
  status: {message: SIM_Status, bus: main, alive: Status_Alive, overruns: OverrunCount, worst_compute_us: WorstComputeTime, fault_flags: FaultFlags, timeout_flags: TimeoutFlags, e2e_failed: E2EFailed}   # heartbeat 0x2F0; null = none
  diagnostics: {message: SIM_Diagnostics, bus: main, alive: Diag_Alive, flags: DiagFlags, malformed: MalformedCount, remote: RemoteCount, error_frames: ErrorFrameCount, fd_frames: FdFrameCount, unknown_ids: UnknownIdCount, value_faults: ValueFaultCount, bus_errors: BusErrorCount}   # bus-health counters 0x2F1; null = none
  # AUTOSAR E2E per message (sent: counter + CRC after encoding; received: checked, a failed frame not used):
  # profile P02 (data_ids: 16 x 8 bit, by counter) or P05 (data_id: 16 bit); max_delta_counter (1 = no frame
  # may be lost), timeout_s (s without a usable frame -> SIM_Status E2EFailed; (0, 3600]; null = none). Ids: estimate
  # (a project takes them from its E2E configuration)
  e2e:   # message name: its protection
    SIM_Torques: {profile: P05, data_id: 0x0201}       # 0x201 sent: CRC bytes 0-1, counter byte 2
    SIM_LoadTorques: {profile: P05, data_id: 0x0202}   # 0x202 sent
    ECU_AcCommand: {profile: P02, data_ids: [0x11, 0x12, 0x13, 0x14, 0x15, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x1B, 0x1C, 0x1D, 0x1E, 0x1F, 0x20], max_delta_counter: 1, timeout_s: null}   # 0x110 received: CRC byte 0, counter byte 1 low nibble
  # plant output: measured signal in a recorded log, for `auxhil validate` (message, signal, bus, factor)
  measured:   # a vehicle data logger's frames (dbc/auxhil.dbc VEH_Measurements, 0x300); factor [-1e6, 1e6], not 0 (as inputs' factor)
    alt_current_a: {message: VEH_Measurements, signal: MeasAltCurrent, bus: main, factor: 1.0}   # A
    battery_voltage_v: {message: VEH_Measurements, signal: MeasBatteryVoltage, bus: main, factor: 1.0}   # V
    crank_load_torque_nm: {message: VEH_Measurements, signal: MeasCrankLoadTorque, bus: main, factor: 1.0}   # Nm
    pump_pressure_bar: {message: VEH_Measurements, signal: MeasPumpPressure, bus: main, factor: 1.0}   # bar

# Hydraulic power steering vane pump (thesis 2.3, 4.3; docs/pump.md).  The thesis
# gives no numbers ("estimated from pictures", 6.1.3): the geometry below is a
# typical ~10 cm3/rev HPAS pump; pressures gauge (over the vented reservoir).
pump:
  vanes: 10                      # count N; [4, 24] (range: vane pumps have 8-14 vanes, 4 is the fewest that seal two chambers); thesis 2.3.2: "usually 10"
  efficiency: 0.85               # - eta of (4.38); (0, 1] (range: an efficiency); estimate: vane pump overall efficiency 0.8-0.9
  friction_coefficient: 0.05     # - mu_f of (4.46); [0, 1] (range: steel on steel, dry, is ~0.6); thesis 4.3.2: 0.01-0.1 for lubricated steel/steel
  rotor_radius_m: 0.0215         # m L_1 (also the chamber's semi-minor axis); [0.001, 0.2] (range: car and truck steering pumps' rotors 15-40 mm); estimate: ~10 cm3/rev pump
  chamber_major_radius_m: 0.0245 # m L_2; [0.001, 0.2] (range: and > rotor_radius_m); estimate: 3 mm vane stroke, gives 9.7 cm3/rev with the values here
  chamber_depth_m: 0.012         # m b_l; [1e-4, 0.2] (range: rotor widths 8-25 mm); estimate: rotor width of a ~10 cm3/rev pump
  vane_length_m: 0.010           # m L_v radial; [1e-4, 0.2] (range: between the stroke L_2 - L_1 and rotor_radius_m); estimate: > 3 mm stroke, keeps the vane well in its slit
  vane_mass_kg: 0.0017           # kg m_v; (0, 0.1] (range: a 100 g vane would be a 40 mm steel plate); estimate: steel 7850 kg/m3 x 10 x 12 x 1.8 mm
  inlet_open_deg: 18.0           # deg phi_1 (second chamber +180); [0, 180] (range: each port of a chamber lies in its half turn); estimate: zero-lap timing for N = 10,
  inlet_close_deg: 72.0          # deg phi_2; [0, 180];   the seal meets the inlet only while it swells and the
  outlet_open_deg: 108.0         # deg phi_3; [0, 180];   outlet only while it shrinks (lands = one pitch, 36 deg)
  outlet_close_deg: 162.0        # deg phi_4; [0, 180]
  port_area_m2: 1.0e-4           # m2 A_b of (4.56) when a seal fully faces a port; (0, 1e-3] (range: 10 cm^2, larger than the pump's side plate); estimate: kidney ports in both side plates
  discharge_coefficient: 0.7     # - C_d of (4.56); (0, 1] (range: an orifice's C_d); estimate: sharp-edged orifice 0.6-0.7
  oil_density_kg_m3: 870.0       # kg/m3 rho; [100, 2000] (range: hydraulic oils 820-900, fire-resistant fluids up to 1300); data sheet: power steering fluid / ATF at 40 C, 850-870
  oil_bulk_modulus_pa: 1.4e+9    # Pa beta of (4.54); [1e7, 1e11] (range: aerated oil ~0.1 GPa to steel's 160 GPa); data sheet: mineral hydraulic oil 1.4-1.6 GPa, air-free
  intake_pressure_bar: 0.0       # bar gauge p_l; [-0.9, 0] (range: vented or sucked reservoirs); estimate: inlet at the vented reservoir (thesis 6.1.3: "typical")
  cavitation_pressure_bar: -0.95 # bar gauge; [-1.01325, 0] (range: vacuum to atmosphere, below intake_pressure_bar); estimate: air release near 0.05 bar absolute, the seal floor
  standby_pressure_bar: 4.0      # bar gauge; (0, 250] (range: below relief_pressure_bar); estimate: open-centre gear at 8 L/min, wheel released (2-5 typical)
  boost_torque_nm: [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]         # Nm |steering torque|; [0, 100] (range: each; a driver's hand torque stays below ~20 Nm); thesis 2.3.1 boost curve [13], estimate
  boost_pressure_bar: [0.0, 2.0, 8.0, 20.0, 40.0, 70.0, 110.0] # bar assist pressure at those torques; [0, 250] (range: each; passenger-car HPAS relief valves 90-150 bar); estimate: typical HPAS curve
  relief_pressure_bar: 100.0     # bar gauge; (0, 250] (range: passenger-car HPAS relief valves 90-150 bar); estimate: HPAS relief valves 90-120 bar
  flow_limit_l_min: 8.0          # L/min; (0, 100] (range: car and truck steering pumps deliver 6-20 L/min); estimate: HPAS flow-control valves regulate 7-10 L/min
  bypass_area_m2: 3.0e-6         # m2 ECU bypass valve fully open (thesis 2.3.2); [0, 1e-3] (range: as port_area_m2); estimate: open at standby it takes 1/3 of the flow
  valve_time_constant_s: 0.02    # s solenoid lag; (0, 10] (range: solenoids settle in ms to 0.1 s); estimate: L/R of a small proportional solenoid (thesis 2.3.2: "not instantaneous")
  inertia_kg_m2: 1.2e-3          # kg m2 rotor + vanes + pulley; [0, 0.1] (range: 0.1 is a 5 kg disc of 400 mm, no auxiliary); estimate: 0.5 kg pulley of 130 mm dominates
  pressure_model: ode            # ode | profile; mil seal pressure from (4.57) or the prescribed profile (4.58)
  mil_max_angle_step_deg: 1.0    # deg; [0.01, 10] (range: 10 deg is more than a quarter of a vane pitch); estimate: 36 substeps per vane pitch resolve the ripple's first harmonics

# AC swash-plate compressor (thesis 2.1, 4.1, 5.2.1; docs/compressor.md).
compressor:
  cylinders: 7                     # -; [1, 12] (range: swash-plate compressors have 5-10 pistons); Sanden SD7V16 class variable compressor: 7 pistons (thesis 2.1.2: 2 to 7)
  bore_m: 0.0295                   # m; [0.005, 0.1] (range: car AC compressors' bores are 20-40 mm); estimate: gives 162 cm^3/rev with the values below, the SD7V16 class (~161 cm^3)
  pitch_radius_m: 0.038            # m; [0.005, 0.2] (range: piston circles 30-50 mm); estimate: piston circle of a 120 mm body compressor
  max_swash_angle_deg: 24.0        # deg; (0, 45] (range: hinges allow 20-26 deg); estimate: 35 mm stroke at r = 38 mm (typical 20-26 deg)
  clearance_volume_m3: 7.0e-7      # m^3; (0, 1e-5] (range: 10 cm^3, the whole swept volume of a large cylinder); estimate: 3 % of the 23 cm^3 swept per cylinder (2-5 % typical), docs/compressor.md
  pivot: fixed_tdc                 # fixed_tdc | centre; the hinge of a variable compressor keeps TDC at the valve plate; centre = thesis (4.7)
  piston_mass_kg: 0.08             # kg; [0, 1] (range: aluminium pistons 50-150 g); estimate: aluminium piston with two slippers
  friction_coefficient: 0.02       # -; [0, 1] (range: steel on steel, dry, is ~0.6); estimate: lubricated slipper on the swash plate (mixed lubrication 0.01-0.05), docs/compressor.md
  suction_pressure_pa: 300000.0      # Pa abs; (0, 5e6] (range: R744 suction reaches 4 MPa (CoolProp), R134a 0.1-0.6 MPa); R134a saturated at about 1 C evaporating (thesis 4.1.2: 0.2-2.4 MPa)
  discharge_pressure_pa: 1700000.0    # Pa abs; (0, 1.5e7] (range: R744 high sides reach 13 MPa (CoolProp), R134a's critical point 4.06 MPa); R134a saturated at about 60 C condensing (CoolProp), a hot-day high side
  crankcase_pressure_pa: 300000.0    # Pa abs; [0, discharge_pressure_pa] (range: between vacuum and the high side); GM V7 description: at full demand the valve leaves no crankcase-suction difference
  refrigerant: R134a               # name in refrigerants below
  refrigerants:
    R134a: {gamma: 0.9695, C: 22088.0}    # -, Pa (m^3/kg)^gamma; gamma [0.5, 2] (range: polytropic exponents of vapours 0.9-1.3), C [100, 1e6]; thesis 4.1.2 (auxhil refrigerant-fit R134a gives 0.9657, 22583)
    R1234yf: {gamma: 0.9455, C: 21240.0}  # -, Pa (m^3/kg)^gamma; gamma [0.5, 2] (range: polytropic exponents of vapours 0.9-1.3), C [100, 1e6]; fitted: auxhil refrigerant-fit R1234yf --pmin-kpa 200 --pmax-kpa 2400
  control: external                # external | internal; thesis 2.1.2 / 4.1.5
  duty_points: [0.0, 0.2, 0.8, 1.0]       # 0..1; [0, 1] (range: each, a PWM duty); estimate: ECV characteristics act between ~20 % and ~80 % PWM duty
  stroke_points: [0.03, 0.03, 1.0, 1.0]   # 0..1 of tan(alpha_max); [0, 1] (range: each, a share of the full stroke); estimate: 3 % minimum stroke keeps oil moving
  swash_time_constant_s: 0.5       # s; (0, 60] (range: crankcase pressure settles within a second or a few); estimate: crankcase pressure settles in about a second (thesis 4.1.5: first order)
  controller_kp: 0.3               # stroke per unit mass-flow error (share of max); [0, 100] (range: stroke per unit error, beyond 100 a switch); estimate: damping 0.55-0.65 with the lag above
  controller_ki_per_s: 2.0         # 1/s; [0, 1000] (range: 1/s); estimate: closed loop settles in 2-3 s from idle to 3000 rpm (docs/compressor.md)
  control_reference_speed_rpm: 1200.0     # rpm at the shaft; (0, 20000] (range: compressor shafts turn below 12000 rpm); estimate: full demand needs full stroke at idle (800 rpm x 1.5)
  clutch_engage_s: 0.05            # s; (0, 2] (range: AC clutches engage in 30-80 ms); estimate: coil current and armature pull-in of an AC clutch, 30-80 ms
  clutch_torque_capacity_nm: 50.0  # Nm; (0, 500] (range: car AC clutches hold 40-60 Nm, truck ones ~150); estimate: static torque of a car AC clutch (40-60 Nm)
  shaft_inertia_kg_m2: 0.0013      # kg m^2; (0, 0.1] (range: 0.1 is a 5 kg disc of 400 mm, no auxiliary); estimate: armature plate 0.5 kg at 55 mm plus shaft and swash plate
  pulley_inertia_kg_m2: 0.003      # kg m^2; [0, 0.1] (range: 0.1 is a 5 kg disc of 400 mm, no auxiliary); estimate: 1.2 kg clutch rotor pulley of 120 mm
  valve_loss_coefficient: 2.0      # -; [0, 20] (range: reed valves with ports 1.5-3); estimate: reed valve with its port, zeta 1.5-3 (docs/compressor.md: valve losses)
  suction_port_area_m2: 9.0e-5     # m^2; [1e-7, 1e-3] (range: 0.36 mm to 36 mm ports); estimate (a 10.7 mm port), fitted: volumetric efficiency falls ~15 points from 1000 to 6000 rpm (docs/compressor.md)
  discharge_port_area_m2: 1.8e-4   # m^2; [1e-7, 1e-3] (range: 0.36 mm to 36 mm ports); estimate: discharge drop ~4 % of p_r at 6000 rpm (port plus its muffler passage)
  piston_clearance_m: 6.0e-6       # m; [0, 1e-4] (range: 100 um would be a worn-out piston); estimate: radial piston-bore gap 5-15 um of coated aluminium pistons (0 = no blow-by)
  piston_seal_length_m: 0.02       # m; [1e-3, 0.1] (range: at most a piston's length); estimate: piston land below the top, ~2/3 of the piston length
  vapour_viscosity_pa_s: 1.2e-5    # Pa s; [1e-6, 1e-4] (range: refrigerant vapours 1e-5 (CoolProp)); CoolProp R134a vapour 0-60 C: 1.1-1.4e-5
  mil_max_step_s: 2.0e-5           # s; [1e-7, 1e-3] (range: 1 ms is 30 deg of shaft at 5000 rpm); estimate: 0.63 deg per step at the 5250 rpm top speed of thesis 5.2.1
  hil_friction_points: 2           # -; [1, 8] (range: count); Gauss-Legendre points per frame for the averaged friction
  torque_table_points: 41          # -; [3, 1000] (range: count); stroke grid of the mean-torque table of the torque limit
  torque_table_max_speed_rpm: 12000.0     # rpm; (0, 50000] (range: above any compressor shaft); 8000 rpm crank x 1.5

# Claw-pole alternator (14 V, ~150 A, 12 poles), thesis 4.2 with the corrections in docs/alternator.md.
# The machine, its diode bridge and the DC-link capacitor; see docs/alternator.md.
alternator:
  poles: 12                              # -, even, [2, 48]; thesis 5.2.2: typically 12 poles
  stator_resistance_ohm: 0.02            # ohm per phase at alternator.thermal.reference_temp_c, [1e-4, 1]; estimate: 15-30 mOhm for 14 V 100-150 A claw-pole stators
  stator_leakage_inductance_h: 1.0e-5    # H, [0, 0.01]; estimate: with L_ms gives L = L_ls + 3/2 L_ms = 70 uH, ~150 A at 6000 rotor rpm
  stator_magnetizing_inductance_h: 4.0e-5  # H, [1e-7, 0.01]; estimate: see stator_leakage_inductance_h
  rotor_resistance_ohm: 2.0              # ohm at alternator.thermal.reference_temp_c, [0.1, 50]; estimate: 1.8-2.8 ohm field windings, ~7 A at 14 V cold
  rotor_leakage_inductance_h: 0.05       # H, [0, 10]; estimate: L_r = 0.25 H, field time constant L_r/R_r = 125 ms (typ. 0.1-0.2 s)
  rotor_magnetizing_inductance_h: 0.2    # H, [1e-3, 10]; estimate: see rotor_leakage_inductance_h
  coupling_coefficient: 1.0              # -, (0, 1]; estimate: the magnetizing inductances share one flux path (leakage is apart): L_sr = sqrt(L_mr L_ms) = 2.83 mH unsaturated
  field_saturation_current_a: 4.5        # A, [0.1, 50] or null = linear; estimate: knee of psi = L_sr i_f / (1 + (i_f/i_sat)^n)^(1/n), 12.25 mWb at 7 A (cut-in ~1170 rotor rpm at full field)
  field_saturation_exponent: 4.0         # -, [1, 20]; estimate: a no-load curve bending over 3-6 A of field current
  diode_forward_drop_v: 0.8              # V, [0, 3]; data sheet: automotive press-fit rectifier diodes ~0.8-1.0 V at rated current
  freewheel_diode_drop_v: 0.7            # V, [0, 3]; estimate: silicon freewheeling diode in the regulator
  dc_link_capacitance_f: 1.0e-3          # F, [1e-7, 10]; estimate: suppression capacitor plus ECU input capacitance on B+ (thesis 4.2.3 further work)
  friction_torque_nm: 0.1                # Nm, [0, 5]; estimate: bearings and brushes, ~60 W at 6000 rotor rpm
  friction_smoothing_rad_s: 1.0          # rad/s, [1e-3, 100]; estimate: friction builds up over the first rad/s (no jump at standstill)
  windage_coefficient_nm_s2: 6.0e-7      # Nm s^2/rad^2, [0, 1e-4]; estimate: fan windage ~150 W at 6000 rotor rpm
  inertia_kg_m2: 0.0025                  # kg m^2, range 0-0.1; estimate: claw-pole rotor, fan and pulley of a 150 A machine
  mil_max_step_s: 1.6e-4                 # s, [1e-7, 1e-3]; thesis 5.2.2: 0.15 ms for 1 rad at 6600 rad/s; 10 substeps per 1.6 ms frame
  hil_map_points_a: 40                   # -, [8, 200]; estimate: bridge map points along a = omega psi / V' (within 1% of mil, tests)
  hil_map_points_b: 7                    # -, [2, 50]; estimate: bridge map points along b = R / (omega L)
  hil_map_steps_per_period: 120          # -, [36, 2000]; estimate: 3 deg steps with in-step diode events: within 0.3% of converged
  hil_map_min_dc_voltage_v: 8.0          # V, [1, 30]; estimate: lowest B+ voltage (plus diode drops) the map spans
  zener_clamp_v: 0.0                     # V; data sheet: Zener rectifiers clamp at 24-32 V in 12 V systems (ISO 16750-2 Test B); 0 = plain diodes, else [16, 60]
  losses:                                # iron and stray load losses, braking torques on the shaft (docs/alternator.md); estimate: the values below, each with its source
    stator_turns_per_phase: 20.0         # -, [1, 200]; estimate: psi / N = 0.6 mWb, one pole's flux of a 95 mm bore, 30 mm stack stator at 0.8 T in the gap
    core_area_m2: 3.8e-4                 # m^2, [1e-5, 0.01]; estimate: 3 teeth of 4.2 mm x 30 mm under a pole: full field (12.25 mWb) gives 1.6 T
    core_mass_kg: 1.0                    # kg, [0, 20]; estimate: 130 / 95 mm x 30 mm stator lamination stack less its slots
    hysteresis_coefficient_w_kg_hz: 0.05 # W/(kg Hz T^alpha), [0, 1]; data sheet: EN 10106 M800-50A (<= 8 W/kg at 1.5 T, 50 Hz), ~80 % of it hysteresis
    steinmetz_exponent: 2.0              # -, [1, 3]; Bertotti 1998 (Hysteresis in Magnetism, ch. 12): 1.6-2.2 for non-oriented steel near 1.5 T
    eddy_coefficient_w_kg_hz2: 2.2e-4    # W/(kg Hz^2 T^2), [0, 0.01]; Bertotti 1998: classical pi^2 d^2 sigma / (6 rho), 0.5 mm, 4 MS/m, 7650 kg/m^3
    stray_loss_coefficient_ohm_s: 5.7e-7 # ohm s, [0, 1e-4]; IEC 60034-2-1 (2014): assigned additional load losses ~2.3 % of the input of a 2 kW machine (~90 W at 6000 rpm, 150 A)
  thermal:                               # lumped stator / rotor / rectifier nodes, fan cooled (docs/alternator.md); estimate: the values below, each with its source
    reference_temp_c: 20.0               # C, [-40, 200]; IEC 60028: resistances of copper are given at 20 C
    copper_temp_coefficient_per_k: 0.00393  # 1/K, [0, 0.01]; IEC 60028: annealed copper at 20 C
    initial_temp_c: 25.0                 # C, [-40, 200]; estimate: a cold machine at the default under-hood air
    stator_heat_capacity_j_k: 650.0      # J/K, [10, 1e5]; estimate: 1.0 kg steel x 460 + 0.5 kg copper x 385
    rotor_heat_capacity_j_k: 800.0       # J/K, [10, 1e5]; estimate: 1.6 kg claw steel x 460 + 0.2 kg copper x 385
    diode_heat_capacity_j_k: 180.0       # J/K, [1, 1e5]; estimate: 0.2 kg aluminium heat sink x 900
    stator_still_conductance_w_k: 1.0    # W/K, [0, 1000]; estimate: natural convection of the housing at standstill
    stator_fan_conductance_w_k: 11.0     # W/K at fan_reference_speed_rpm, [0, 1000]; estimate: the stator settles ~105 K over ambient at full load, 6000 rpm (insulation class H: 180 C)
    rotor_still_conductance_w_k: 0.3     # W/K, [0, 1000]; estimate: through the shaft and bearings
    rotor_fan_conductance_w_k: 0.9       # W/K at fan_reference_speed_rpm, [0, 1000]; estimate: the field winding settles ~80 K over ambient at full load, 6000 rpm
    diode_still_conductance_w_k: 0.5     # W/K, [0, 1000]; estimate: natural convection of the heat sink
    diode_fan_conductance_w_k: 2.0       # W/K at fan_reference_speed_rpm, [0, 1000]; estimate: the diodes settle ~90 K over ambient at 150 A (press-fit diodes: junction 200 C max)
    stator_rotor_conductance_w_k: 1.0    # W/K, [0, 1000]; estimate: conduction and convection across the 0.35 mm air gap
    fan_reference_speed_rpm: 6000.0      # rpm, [100, 30000]; estimate: the rated point of the data sheets' hot output

# The LIN regulator (thesis 2.2.4, 5.2.2); LIN semantics in docs/alternator.md.
regulator:
  pwm_frequency_hz: 400.0                # Hz, [1, 1e5]; thesis 5.2.2: 400 Hz excitation PWM
  proportional_gain_per_v: 0.5           # duty/V, [0, 100]; estimate: tuned for ~0.3 s settling without overshoot at the field's 125 ms lag
  integral_gain_per_v_s: 4.0             # duty/(V s), (0, 1e4]; estimate: see proportional_gain_per_v
  voltage_filter_s: 0.0025               # s, [1e-6, 1]; estimate: one PWM period, removes the six-pulse ripple
  setpoint_min_v: 10.6                   # V, [0, 30]; LIN alternator regulators: set point range 10.6-16.0 V (docs/alternator.md)
  setpoint_max_v: 16.0                   # V, [0, 30], above setpoint_min_v; LIN alternator regulators: set point range 10.6-16.0 V (docs/alternator.md)
  setpoint_step_v: 0.1                   # V, (0, 1]; LIN alternator regulators: 0.1 V resolution
  default_setpoint_v: 13.5               # V, within the set-point range; estimate: typical fallback regulation voltage after a LIN timeout
  default_lrc_s: 0.0                     # s, [0, 60]; estimate: LRC off in fallback mode
  default_exc_limit_a: 8.0               # A, [0, 50]; estimate: no excitation limit below the field's own 16 V / R_r
  lin_timeout_s: 3.0                     # s, [1e-3, 60]; estimate: a few seconds without master frames, typical of LIN regulators
  default_lrc_cutoff_rotor_rpm: 3000.0   # rpm, [0, 30000]; estimate: LRC cut-off after a LIN timeout, as inputs.alternator_lrc_cutoff_rpm
  exc_limit_gain_per_a: 0.2              # duty/A, [0, 100]; estimate: pulls the duty down when the field overshoots its limit
  preexcitation_duty: 0.2                # -, [0, 1]; estimate: pre-excitation duty at standstill, limits the battery drain
  mechanical_flag_rotor_rpm: 500.0       # rpm, [0, 30000]; estimate: below this the regulator sees no phase signal (belt / standstill)
  electrical_flag_margin_v: 0.3          # V, [0, 10]; estimate: the voltage this far below the set point with full duty ...
  electrical_flag_delay_s: 0.5           # s, [0, 60]; estimate: ... for this long raises the electrical flag (no false alarms on load steps)

# 12 V lead-acid battery (thesis 2.2, 5.2.2: stepped slower than the frame).
battery:
  capacity_ah: 70.0                      # Ah, [1, 1000]; estimate: mid-size car starter battery
  initial_soc: 0.9                       # -, [0, 1]; estimate: a healthy battery
  initial_polarization_v: 0.0            # V, [-5, 5]; estimate: rested battery
  ocv_soc: [0.0, 0.25, 0.5, 0.75, 1.0]   # -, [0, 1], increasing; data sheet: lead-acid rest voltage over state of charge
  ocv_v: [11.8, 12.0, 12.2, 12.45, 12.7] # V, (0, 30); data sheet: 11.8 V empty ... 12.7 V full at 25 C
  series_resistance_ohm: 0.006           # ohm, [1e-4, 1]; data sheet: ~5-8 mOhm internal resistance of a 70 Ah battery
  polarization_charge_ohm: 0.15          # ohm, [0, 10]; estimate: charge acceptance ~10 A at 14.3 V and 90% SOC
  polarization_discharge_ohm: 0.01       # ohm, [0, 10]; estimate: small discharge polarisation
  polarization_time_constant_s: 10.0     # s, [1e-3, 1e5]; estimate: diffusion time constant of the RC pair
  step_s: 0.016                          # s, [1e-6, 10]; estimate: 10 frames, thesis 5.2.2 (battery at a slower rate)

# Electrical consumers (constant power from electrical_load_w).
loads:
  voltage_floor_v: 9.0                   # V, [0.1, 14]; estimate: below it the consumers act as a resistance (no division by zero)
