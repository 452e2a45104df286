"""Alternator faults against values worked out by hand: the load dump, an open diode, an open field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import auxhil
from auxhil.devices.alternator import MachineParams, RegulatorParams
from auxhil.faults import FaultSession
from auxhil.signals import RPM_TO_RAD_S

ENGINE_RPM = 2000.0


def _machine(config: auxhil.Config) -> MachineParams:
    return config.section("alternator", MachineParams)


def _open_circuit_v(mp: MachineParams, rotor_rad_s: float, i_f: float) -> float:
    """Open-circuit rectified voltage: the bridge stops conducting when the line EMF peak
    sqrt(3) omega_e psi(i_f) equals V + 2 V_d (psi = L_sr i_f bent by the claw poles' saturation)."""
    return math.sqrt(3.0) * mp.pole_pairs * rotor_rad_s * mp.flux_linkage_wb(i_f) - 2.0 * mp.diode_forward_drop_v


def _load_dump(overrides: list[str], load_w: float = 100.0, after_s: float = 0.6) -> tuple[dict[str, np.ndarray], float,
                                                                                              float, auxhil.Config]:
    """hil plant charging a half-empty battery at high current; battery off at 1.0 s.

    Returns the traces from the disconnection on, the field current and alternator current at it, and the config."""
    config = auxhil.load_config(overrides=["battery.initial_soc=0.3", *overrides])
    plant = auxhil.build_plant(config, "hil")
    session = FaultSession(plant)
    u = {"engine_speed_rpm": ENGINE_RPM, "electrical_load_w": load_w, "alternator_setpoint_v": 14.3}
    for _ in range(round(1.0 / plant.h)):
        y = plant.step(u)
    i_f0 = plant.states[1].i_f
    current0 = y["alt_current_a"]
    fault = session.inject("alternator.battery_disconnect", source="test")
    assert fault.applied_tick == plant.tick
    rows = [plant.step(u) for _ in range(round(after_s / plant.h))]
    traces = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    return traces, i_f0, current0, config


def test_load_dump_peak_is_the_open_circuit_emf_and_the_regulator_cuts_the_field() -> None:
    traces, i_f0, current0, config = _load_dump([])
    mp = _machine(config)
    w = ENGINE_RPM * RPM_TO_RAD_S * config.belt.alternator_speed_ratio
    assert current0 > 100.0  # disconnected at high current
    v = traces["alt_voltage_v"]
    peak = v.max()
    # the 1 mF capacitor charges within a frame or two; the field has fallen by 3 % by then, and the
    # bridge still delivers the 100 W load's 1.5 A a few per cent below cut-in (its current rises as
    # (a - a_c)^(3/2)): the peak sits up to 10 % below the open-circuit voltage at disconnection
    v_oc0 = _open_circuit_v(mp, w, i_f0)
    assert 0.9 * v_oc0 < peak <= v_oc0, (peak, v_oc0)
    # the regulator cuts the field within two frames; the battery keeps its open-circuit voltage
    assert (traces["alt_duty"][2:round(0.1 / 0.0016)] == 0.0).all()
    assert (traces["battery_current_a"] == 0.0).all()
    assert 11.0 < traces["battery_voltage_v"][-1] < 14.0


def test_without_load_the_peak_is_the_open_circuit_emf_exactly() -> None:
    traces, _, _, config = _load_dump([], load_w=0.0, after_s=0.1)
    mp = _machine(config)
    w = ENGINE_RPM * RPM_TO_RAD_S * config.belt.alternator_speed_ratio
    v = traces["alt_voltage_v"]
    k = int(np.argmax(traces["alt_current_a"] <= 0.0))  # the first step the bridge blocks
    assert k > 0
    # only the capacitor: the bridge conducts until B+ reaches the open-circuit voltage of the step's
    # flux (the field current at the step's start), then blocks
    # (1.5 %: the hil bridge map's bilinear interpolation next to cut-in)
    assert_allclose(v[k], _open_circuit_v(mp, w, traces["alt_exc_current_a"][k - 1]), rtol=0.015)
    # and nothing discharges it afterwards (an ideal capacitor; the field decays behind blocked diodes)
    assert_allclose(v[-1], v[k], rtol=1e-6)  # the node solve converges to 1e-9 V per step


def test_load_dump_decays_with_the_field_time_constant() -> None:
    traces, _, _, config = _load_dump([])
    mp = _machine(config)
    h = 0.0016
    k0, k1 = round(0.02 / h), round(0.1 / h)  # until B+ is back near the set point and the switch is on again
    r_f = mp.rotor_resistance_at(traces["alt_rotor_temp_c"][k0])  # the winding at its temperature (~26 C)
    tau = mp.rotor_inductance_h / r_f
    # with the switch off the field freewheels: L di/dt = -R i - V_fw, so i + V_fw/R decays with L/R
    i = traces["alt_exc_current_a"] + mp.freewheel_diode_drop_v / r_f
    slope = np.polyfit(np.arange(k0, k1) * h, np.log(i[k0:k1]), 1)[0]
    # explicit Euler at h: the decay per step is 1 - h/tau, i.e. ln(1 - h/tau)/h (0.6 % from -1/tau)
    assert_allclose(-1.0 / slope, tau, rtol=0.01)
    # and B+ follows the open-circuit voltage of the decaying field, a few per cent below it: the bridge
    # delivers the load's 3-4 A just above cut-in, where its current rises as (a - a_c)^(3/2)
    w = ENGINE_RPM * RPM_TO_RAD_S * config.belt.alternator_speed_ratio
    for t in (0.03, 0.06, 0.1):
        k = round(t / h)
        v_oc = _open_circuit_v(mp, w, traces["alt_exc_current_a"][k])
        assert 0.9 * v_oc < traces["alt_voltage_v"][k] < v_oc


def test_a_zener_bridge_clamps_the_load_dump() -> None:
    traces, _, current0, _ = _load_dump(["alternator.zener_clamp_v=32"])
    peak = traces["alt_voltage_v"].max()
    # the Zener branch (32 V behind 20 mOhm) takes at most the whole bridge current
    assert 32.0 <= peak <= 32.0 + current0 * 0.02 + 0.5
    assert peak < 0.6 * 65.0  # far below the unclamped ~63 V


def _mil_current(diode: int | None, open_phase: int | None = None, seconds: float = 0.8) -> np.ndarray:
    """alt_current_a of the in-cycle model at every 0.16 ms step, 1000 engine rpm, full load."""
    plant = auxhil.build_plant(auxhil.load_config(), "mil", step_s=1.6e-4)
    session = FaultSession(plant)
    if diode is not None:
        session.inject("alternator.diode_open", {"diode": diode})
    if open_phase is not None:
        session.inject("alternator.phase_open", {"phase": open_phase})
    u = {"engine_speed_rpm": 1000.0, "electrical_load_w": 1500.0, "alternator_setpoint_v": 14.3}
    rows = [plant.step(u) for _ in range(round(seconds / plant.h))]
    return np.array([(r["alt_current_a"], r["alt_torque_nm"]) for r in rows[-round(0.4 / plant.h):]])


def _line(x: np.ndarray, h: float, f_hz: float) -> float:
    """Amplitude of the spectral line at ``f_hz`` (the window holds whole periods)."""
    spec = np.abs(np.fft.rfft(x - x.mean())) * 2.0 / len(x)
    f = np.fft.rfftfreq(len(x), h)
    j = int(np.argmin(np.abs(f - f_hz)))
    return float(spec[j - 1:j + 2].max())


@pytest.fixture(scope="module")
def healthy_mil() -> np.ndarray:
    return _mil_current(None)


def test_an_open_diode_adds_the_electrical_frequency_and_lowers_the_maximum_current(healthy_mil: np.ndarray) -> None:
    faulted = _mil_current(2)
    h = 1.6e-4
    mp = _machine(auxhil.load_config())
    f_e = mp.pole_pairs * 1000.0 * 3.0 / 60.0  # (P/2) f_rotor = 300 Hz
    healthy, broken = healthy_mil[:, 0], faulted[:, 0]
    # a healthy bridge: only multiples of 6 f_e (here 6 f_e = 1800 Hz is the ripple line)
    assert _line(healthy, h, 6 * f_e) > 2.0
    for m in (1, 2, 3):
        assert _line(healthy, h, m * f_e) < 0.02 * _line(healthy, h, 6 * f_e)
    # one branch missing: the pattern repeats only once per electrical period
    assert _line(broken, h, f_e) > 5.0 * _line(healthy, h, 6 * f_e)
    assert _line(broken, h, f_e) > 1000.0 * _line(healthy, h, f_e)
    # at full load (1500 W asks more than the machine gives at 3000 rotor rpm) the maximum output falls
    assert broken.mean() < 0.9 * healthy.mean()


def test_an_open_phase_reduces_the_output(healthy_mil: np.ndarray) -> None:
    broken = _mil_current(None, open_phase=1)[:, 0]
    # two phases left: a single-phase bridge, the line at 2 f_e, and clearly less current
    assert broken.mean() < 0.8 * healthy_mil[:, 0].mean()
    assert _line(broken, 1.6e-4, 2 * 300.0) > 10.0 * _line(healthy_mil[:, 0], 1.6e-4, 2 * 300.0)


def test_an_open_field_decays_with_the_field_time_constant() -> None:
    config = auxhil.load_config()
    mp = _machine(config)
    plant = auxhil.build_plant(config, "hil")
    session = FaultSession(plant)
    u = {"engine_speed_rpm": ENGINE_RPM, "electrical_load_w": 800.0}
    for _ in range(round(1.0 / plant.h)):
        plant.step(u)
    session.inject("alternator.field_open")
    rows = [plant.step(u) for _ in range(round(0.3 / plant.h))]
    r_f = mp.rotor_resistance_at(rows[10]["alt_rotor_temp_c"])  # the winding at its temperature (~26 C)
    i = np.array([r["alt_exc_current_a"] for r in rows]) + mp.freewheel_diode_drop_v / r_f
    slope = np.polyfit(np.arange(10, 120) * plant.h, np.log(i[10:120]), 1)[0]
    assert_allclose(-1.0 / slope, mp.rotor_inductance_h / r_f, rtol=0.01)
    # the output falls with the field: the battery takes over the load
    assert rows[-1]["alt_current_a"] < 0.3 * rows[0]["alt_current_a"]
    assert rows[-1]["battery_current_a"] < 0.0


def _regulated(fault: str | None, setpoint_v: float, seconds: float, lin_age: bool = False) -> list[dict[str, float]]:
    plant = auxhil.build_plant(auxhil.load_config(), "hil")
    session = FaultSession(plant)
    if fault:
        session.inject(fault)
    u = {"engine_speed_rpm": ENGINE_RPM, "electrical_load_w": 300.0, "alternator_setpoint_v": setpoint_v}
    return [plant.step(u) for _ in range(round(seconds / plant.h))]


def test_lin_lost_falls_back_to_the_regulators_default_set_point() -> None:
    rp = auxhil.load_config().section("regulator", RegulatorParams)
    # the ECU asks for 12.0 V (alternator idle, the battery carries B+); the regulator's wire is cut at t = 0
    rows = _regulated("regulator.lin_lost", 12.0, rp.lin_timeout_s + 3.0)
    before = rows[round((rp.lin_timeout_s - 0.5) / 0.0016)]
    assert before["alt_flag_lin_timeout"] == 0.0  # not before the timeout
    assert before["battery_voltage_v"] < rp.default_setpoint_v - 0.4
    # after it the regulator's own default set point is in force and B+ is regulated to it
    after = rows[-1]
    assert after["alt_flag_lin_timeout"] == 1.0
    assert after["alt_setpoint_active_v"] == rp.default_setpoint_v
    assert_allclose(after["battery_voltage_v"], rp.default_setpoint_v, atol=0.1)


def test_stuck_full_field_climbs_above_the_set_point_as_the_battery_absorbs() -> None:
    config = auxhil.load_config()
    mp = _machine(config)
    rows = _regulated("regulator.stuck_full_field", 13.5, 3.0)
    v = np.array([r["alt_voltage_v"] for r in rows])
    assert all(r["alt_duty"] == 1.0 for r in rows)
    # full field: L_f di/dt = V - R_f i, so on a slow ramp of B+ the field lags it by tau:
    # i = (V - tau dV/dt) / R_f
    last = rows[-1]
    r_f = mp.rotor_resistance_at(last["alt_rotor_temp_c"])  # the winding at its temperature
    tau = mp.rotor_inductance_h / r_f
    dv_dt = (v[-1] - v[-201]) / (200 * 0.0016)
    assert_allclose(last["alt_exc_current_a"], (v[-1] - tau * dv_dt) / r_f, rtol=0.003)
    # the battery absorbs the surplus: B+ = E + R0 I above the set point and still rising
    assert last["battery_current_a"] > 20.0
    assert v[-1] > 13.5 + 0.5
    assert v[-1] > v[round(1.5 / 0.0016)]


def test_a_shorted_diode_pulses_the_torque_at_the_electrical_frequency(healthy_mil: np.ndarray) -> None:
    plant = auxhil.build_plant(auxhil.load_config(), "mil", step_s=1.6e-4)
    FaultSession(plant).inject("alternator.diode_short", {"diode": 0})
    u = {"engine_speed_rpm": 1000.0, "electrical_load_w": 1500.0, "alternator_setpoint_v": 14.3}
    rows = [plant.step(u) for _ in range(round(0.8 / plant.h))][-round(0.4 / plant.h):]
    torque = np.array([r["alt_torque_nm"] for r in rows])
    current = np.array([r["alt_current_a"] for r in rows])
    f_e = 300.0
    # the short circulates current through the bridge each period: a torque line at f_e, none when healthy
    assert _line(torque, 1.6e-4, f_e) > 0.2 * abs(torque.mean())
    assert _line(healthy_mil[:, 1], 1.6e-4, f_e) < 0.01 * _line(torque, 1.6e-4, f_e)
    # and the power goes into the short, not to B+: the output collapses while the shaft still takes
    # several times the electrical output (copper and diode losses of the circulating current)
    voltage = np.array([r["alt_voltage_v"] for r in rows])
    assert current.mean() < 0.3 * healthy_mil[:, 0].mean()
    p_mech = torque.mean() * 1000.0 * 3.0 * RPM_TO_RAD_S
    assert p_mech > 3.0 * (current * voltage).mean()
